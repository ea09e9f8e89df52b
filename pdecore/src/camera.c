/*
 * The pinhole + Brown-Conrady lens model of the capture format, forward and inverse.
 */
#include "pdecore/camera.h"
#include "pdecore/pdmath.h"

int pde_lens_check(const pde_lens *lens)
{
    if (lens == NULL) {
        return PDE_EINVAL;
    }
    const pde_real v[4] = {lens->fx, lens->fy, lens->cx, lens->cy};
    for (int i = 0; i < 4; i++) {
        if (!pde_isfinite(v[i])) {
            return PDE_EDOM;
        }
    }
    for (int i = 0; i < 5; i++) {
        if (!pde_isfinite(lens->dist[i])) {
            return PDE_EDOM;
        }
        if (!(pde_fabs(lens->dist[i]) < PDE_R(10))) {
            return PDE_EINVAL;
        }
    }
    if (!(lens->fx > PDE_R(0)) || !(lens->fy > PDE_R(0))) {
        return PDE_EINVAL;
    }
    if (lens->width < 1 || lens->width > 16384 || lens->height < 1 || lens->height > 16384) {
        return PDE_EINVAL;
    }
    return 0;
}

int pde_rig_check(const pde_rig *rig)
{
    if (rig == NULL) {
        return PDE_EINVAL;
    }
    int err = pde_lens_check(&rig->camera);
    if (err) {
        return err;
    }
    err = pde_lens_check(&rig->projector);
    if (err) {
        return err;
    }
    for (int i = 0; i < 9; i++) {
        if (!pde_isfinite(rig->R[i])) {
            return PDE_EDOM;
        }
    }
    for (int i = 0; i < 3; i++) {
        if (!pde_isfinite(rig->t[i])) {
            return PDE_EDOM;
        }
    }
    const pde_real *R = rig->R;
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            pde_real d = R[i] * R[j] + R[3 + i] * R[3 + j] + R[6 + i] * R[6 + j];
            pde_real want = i == j ? PDE_R(1) : PDE_R(0);
            if (pde_fabs(d - want) > PDE_R(1e-4)) {
                return PDE_EINVAL;
            }
        }
    }
    pde_real det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
                   R[2] * (R[3] * R[7] - R[4] * R[6]);
    if (det < PDE_R(0)) {
        return PDE_EINVAL;
    }
    if (rig->t[0] == PDE_R(0) && rig->t[1] == PDE_R(0) && rig->t[2] == PDE_R(0)) {
        return PDE_EINVAL;
    }
    return 0;
}

void pde_lens_distort(const pde_lens *lens, pde_real x, pde_real y, pde_real *xd, pde_real *yd)
{
    const pde_real *d = lens->dist;
    pde_real r2 = x * x + y * y;
    pde_real radial = PDE_R(1) + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
    *xd = x * radial + PDE_R(2) * d[2] * x * y + d[3] * (r2 + PDE_R(2) * x * x);
    *yd = y * radial + d[2] * (r2 + PDE_R(2) * y * y) + PDE_R(2) * d[3] * x * y;
}

int pde_lens_project(const pde_lens *lens, const pde_real X[3], pde_real *u, pde_real *v)
{
    if (!pde_isfinite(X[0]) || !pde_isfinite(X[1]) || !pde_isfinite(X[2]) || !(X[2] > PDE_R(0))) {
        return PDE_EDOM;
    }
    pde_real xd, yd;
    pde_lens_distort(lens, X[0] / X[2], X[1] / X[2], &xd, &yd);
    *u = lens->fx * xd + lens->cx;
    *v = lens->fy * yd + lens->cy;
    return 0;
}

bool pde_lens_is_pinhole(const pde_lens *lens)
{
    for (int i = 0; i < 5; i++) {
        if (lens->dist[i] != PDE_R(0)) {
            return false;
        }
    }
    return true;
}

int pde_lens_undistort(const pde_lens *lens, pde_real u, pde_real v, pde_real *x, pde_real *y)
{
    const pde_real tol = PDE_REAL_IS_FLOAT ? PDE_R(5e-7) : PDE_R(1e-13);
    pde_real tx = (u - lens->cx) / lens->fx, ty = (v - lens->cy) / lens->fy;
    if (!pde_isfinite(tx) || !pde_isfinite(ty)) {
        return PDE_EDOM;
    }
    pde_real px = tx, py = ty;
    for (int it = 0; it < 50; it++) {
        pde_real dx, dy, J[4];
        pde_lens_distort_jac(lens, px, py, &dx, &dy, J);
        pde_real ex = dx - tx, ey = dy - ty;
        pde_real det = J[0] * J[3] - J[1] * J[2];
        if (pde_fabs(ex) <= tol && pde_fabs(ey) <= tol) {
            /* a root past a fold of the distortion (where the image turns over, or
             * through the centre) is not the point the lens saw: there the Jacobian,
             * the identity for a pinhole, is no longer positive definite */
            if (!(det > PDE_R(0)) || !(J[0] > PDE_R(0)) || !(J[3] > PDE_R(0))) {
                return PDE_ECONV;
            }
            *x = px;
            *y = py;
            return 0;
        }
        if (!(pde_fabs(det) > PDE_R(1e-6))) {
            return PDE_ECONV;
        }
        px -= (J[3] * ex - J[1] * ey) / det;
        py -= (-J[2] * ex + J[0] * ey) / det;
        if (!pde_isfinite(px) || !pde_isfinite(py) || pde_fabs(px) > PDE_R(100) ||
            pde_fabs(py) > PDE_R(100)) {
            return PDE_ECONV;
        }
    }
    return PDE_ECONV;
}

void pde_rig_to_projector(const pde_rig *rig, const pde_real Xc[3], pde_real Xp[3])
{
    const pde_real *R = rig->R;
    for (int i = 0; i < 3; i++) {
        Xp[i] = R[3 * i] * Xc[0] + R[3 * i + 1] * Xc[1] + R[3 * i + 2] * Xc[2] + rig->t[i];
    }
}
