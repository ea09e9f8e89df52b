/*
 * Camera and projector lens model: pinhole with Brown-Conrady distortion, exactly as
 * OpenCV's projectPoints with dist = [k1, k2, p1, p2, k3] (docs/capture-format.md,
 * "Conventions"). The projector is an inverse camera with the same model; a point
 * X_c in camera coordinates is X_p = R X_c + t in projector coordinates.
 *
 * Image coordinates: pixel (column i, row j) has its centre at (x = i, y = j).
 *
 * Stack bound: 256 bytes for any function declared here, on Cortex-M0+ and M4F: its
 * worst call chain with a margin (`make size` lists each chain; make test checks the
 * bound, scripts/stack.py).
 */
#ifndef PDECORE_CAMERA_H
#define PDECORE_CAMERA_H

#include "pdecore/pde.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct pde_lens {
    int width, height;      /* image size in pixels */
    pde_real fx, fy;        /* focal lengths in pixels, > 0 */
    pde_real cx, cy;        /* principal point in pixels */
    pde_real dist[5];       /* k1, k2, p1, p2, k3 */
} pde_lens;

/* Camera + projector, as a capture's "calibration" block. */
typedef struct pde_rig {
    pde_lens camera;
    pde_lens projector;
    pde_real R[9];          /* projector_from_camera rotation, row-major */
    pde_real t[3];          /* projector_from_camera translation, mm */
} pde_rig;

/* Checks a lens (finite values, fx, fy > 0, |dist| < 10, size 1..16384).
 * Returns 0, PDE_EDOM or PDE_EINVAL. */
int pde_lens_check(const pde_lens *lens);

/* Checks a rig: both lenses, R a rotation (R^T R = I within 1e-4, det +1), t not zero. */
int pde_rig_check(const pde_rig *rig);

/* Distortion of normalised coordinates (x, y) -> (xd, yd). */
void pde_lens_distort(const pde_lens *lens, pde_real x, pde_real y, pde_real *xd, pde_real *yd);

/* The distortion and its Jacobian J = d(xd, yd)/d(x, y), row-major {dxd/dx, dxd/dy,
 * dyd/dx, dyd/dy} (the Brown-Conrady Jacobian is symmetric: J[1] = J[2]). Inline: it is
 * the inner step of every undistortion and of the triangulation's Newton polish. */
static inline void pde_lens_distort_jac(const pde_lens *lens, pde_real x, pde_real y,
                                        pde_real *xd, pde_real *yd, pde_real J[4])
{
    const pde_real *d = lens->dist;
    const pde_real k1 = d[0], k2 = d[1], p1 = d[2], p2 = d[3], k3 = d[4];
    pde_real r2 = x * x + y * y;
    pde_real radial = PDE_R(1) + r2 * (k1 + r2 * (k2 + r2 * k3));
    pde_real dr = k1 + r2 * (PDE_R(2) * k2 + PDE_R(3) * k3 * r2); /* d radial / d r^2 */
    *xd = x * radial + PDE_R(2) * p1 * x * y + p2 * (r2 + PDE_R(2) * x * x);
    *yd = y * radial + p1 * (r2 + PDE_R(2) * y * y) + PDE_R(2) * p2 * x * y;
    pde_real cross = PDE_R(2) * (x * y * dr + p1 * x + p2 * y);
    J[0] = radial + PDE_R(2) * x * x * dr + PDE_R(2) * p1 * y + PDE_R(6) * p2 * x;
    J[1] = cross;
    J[2] = cross;
    J[3] = radial + PDE_R(2) * y * y * dr + PDE_R(6) * p1 * y + PDE_R(2) * p2 * x;
}

/* True when every distortion coefficient is zero (the lens is a pinhole). */
bool pde_lens_is_pinhole(const pde_lens *lens);

/* Projects a point in the lens's own frame (Z > 0) to pixel coordinates.
 * Returns 0, or PDE_EDOM when Z <= 0 or the input is not finite. */
int pde_lens_project(const pde_lens *lens, const pde_real X[3], pde_real *u, pde_real *v);

/* Inverse of the distortion: the normalised, undistorted (x, y) whose image is pixel
 * (u, v). Newton's method with the analytic Jacobian from (x, y) = the distorted point;
 * stops when the re-distorted point is within 1e-13 (double) or 5e-7 (float) of the
 * target in normalised units (1.4e-10 px, 7e-4 px at f = 1400), or after 50 steps.
 * Returns 0; PDE_EDOM for non-finite input; PDE_ECONV when the distortion is not
 * invertible there (a singular Jacobian, divergence, no convergence, or a root beyond a
 * fold of the distortion, where its Jacobian is not positive definite). */
int pde_lens_undistort(const pde_lens *lens, pde_real u, pde_real v, pde_real *x, pde_real *y);

/* Transforms a camera-frame point into the projector frame: Xp = R Xc + t. */
void pde_rig_to_projector(const pde_rig *rig, const pde_real Xc[3], pde_real Xp[3]);

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_CAMERA_H */
