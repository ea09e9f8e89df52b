/*
 * Triangulation: where each camera pixel's ray meets the light of the projector column
 * the decoder found for it (pdecore/sl.h), as XYZ in camera millimetres (the capture
 * format's camera frame: +x right, +y down, +z forward), with a depth uncertainty from
 * the pattern's modulation and the geometry.
 *
 * Per calibration, pde_tri_init precomputes into the caller's workspace:
 *  - the undistorted ray of every camera pixel centre, (xn, yn, 1) (pde_lens_undistort,
 *    to 1e-13 in normalised units in double);
 *  - when the projector lens distorts, a column is not a plane but a ruled surface: the
 *    projector rays (a, b, 1) whose distorted image lies on column u. For every integer
 *    column the surface is tabulated as a(b), a degree-8 Chebyshev interpolant over the
 *    projector's rows (9 exact points); a sub-pixel column interpolates its neighbours'
 *    coefficients. Per pixel, the camera ray's epipolar line meets this surface (two
 *    fixed-point steps from the pinhole column plane, within about 1e-5 px), then one
 *    Newton step on the depth with the exact projector model (its residual squared:
 *    ~1e-12 px); pixels whose guess was off by more than quad_px iterate Newton until the
 *    reprojected column is within tol_px (1e-9 px in double, 1e-3 in float). Triangulating a point projected through both lenses recovers it to
 *    better than 1e-6 mm in double (tests/pdecore/test_tri.c).
 *  - Without projector distortion a column is a plane whose coefficients are linear in
 *    the column, so the depth is one division: Z = (a t2 - t0) / (R0.d - a R2.d),
 *    a = (u - cx) / fx, d the pixel's ray, R_i the rows of projector_from_camera.
 *
 * Depth uncertainty: sigma_z = |dZ/du| sigma_u, with dZ/du from the same geometry and
 * sigma_u = floor_px + k / modulation (pde_sl_sigma_model gives k and floor_px for a
 * decoder and an input noise). It is the 1-sigma depth noise from the decoded column
 * alone (the calibration's own error is not in it).
 *
 * Every function returns 0 or a negative PDE_E* code.
 */
#ifndef PDECORE_TRI_H
#define PDECORE_TRI_H

#include "pdecore/pde.h"
#include "pdecore/camera.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The triangulator: the caller owns it and the workspace it points into; every field is
 * private to tri.c. */
typedef struct pde_tri {
    int width, height;            /* camera */
    int proj_width, proj_height;
    pde_real R[9], t[3];          /* projector_from_camera */
    pde_lens cam, proj;
    bool pinhole;                 /* the projector lens does not distort */
    pde_real *rays;               /* width * height xn, then as many yn (NaN: no ray) */
    pde_real *cols;               /* 9 per projector column: a(b), Chebyshev in s */
    pde_real bm, bh, ibh;         /* s = (b - bm) / bh */
    pde_real ifx;                 /* 1 / projector fx */
    pde_real tol_px, quad_px;     /* Newton: converged; one last step suffices */
    int max_iter;
} pde_tri;

/* Workspace bytes for a rig. Returns 0, or the codes of pde_rig_check. */
int pde_tri_workspace_size(const pde_rig *rig, size_t *bytes);

/* Precomputes rays and column surfaces for a rig (a few ms for 1280 x 800). work:
 * work_size bytes aligned to PDE_ALIGN, owned by the caller while t is used.
 * Returns 0; the codes of pde_rig_check; PDE_ENOSPC when work_size is too small;
 * PDE_ECONV when the projector's distortion cannot be inverted over its image. Camera
 * pixels whose distortion cannot be inverted get no ray (their points are invalid). */
int pde_tri_init(pde_tri *t, const pde_rig *rig, void *work, size_t work_size);

/* One point, exactly: the camera image point (cu, cv) (pixels, any sub-pixel position)
 * lit by projector column u (projector px). Writes X[3] (camera mm) and, when not
 * NULL, dZ/du (mm per projector px). Returns 0; PDE_EDOM for non-finite input;
 * PDE_ECONV when the camera point cannot be undistorted or the depth does not converge;
 * PDE_EDEGEN when the ray is parallel to the column or the point is behind the camera
 * or the projector. */
int pde_tri_point(const pde_tri *t, pde_real cu, pde_real cv, pde_real u, pde_real X[3],
                  pde_real *dzdu);

/* The organised point grid from the fixed-point decoder's output (pde_sl_fx_finish):
 * x_q16 (width * height, PDE_SL_X_INVALID where invalid) and modulation (DN; may be
 * NULL: sigma_u = floor_px). Writes X, Y, Z (mm; each may be NULL except Z) and
 * sigma_z (mm; may be NULL), width * height each, row-major; NaN where the decoder
 * found nothing or the intersection fails. *valid (may be NULL): the count of points
 * written. Returns 0, or PDE_EINVAL for a NULL x_q16 or Z. */
int pde_tri_points_fx(const pde_tri *t, const int32_t *x_q16, const uint16_t *modulation,
                      pde_real k, pde_real floor_px, pde_real *X, pde_real *Y, pde_real *Z,
                      pde_real *sigma_z, size_t *valid);

/* pde_tri_points_fx with the decoder's per-pixel Gray level (pde_sl_fx_finish_levels;
 * may be NULL): where level[i] = j > 0, x is the centre of a block of 2^j columns and
 * sigma_u = 2^j / sqrt(12) px replaces floor_px + k / modulation. Returns 0, or
 * PDE_EINVAL for a NULL x_q16 or Z or a level above 15. */
int pde_tri_points_fx_levels(const pde_tri *t, const int32_t *x_q16, const uint16_t *modulation,
                             const uint8_t *level, pde_real k, pde_real floor_px, pde_real *X,
                             pde_real *Y, pde_real *Z, pde_real *sigma_z, size_t *valid);

/* The same from the pde_real decoder's output (pde_sl_finish): x NaN where invalid. */
int pde_tri_points(const pde_tri *t, const pde_real *x, const pde_real *modulation,
                   pde_real k, pde_real floor_px, pde_real *X, pde_real *Y, pde_real *Z,
                   pde_real *sigma_z, size_t *valid);

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_TRI_H */
