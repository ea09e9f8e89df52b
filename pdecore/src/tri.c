/*
 * Triangulation: camera rays meet projector column surfaces (planes for a pinhole
 * projector, ruled surfaces for a distorting one), precomputed per calibration.
 */
#include "pdecore/tri.h"
#include "pdecore/pdmath.h"

static size_t ray_bytes(const pde_rig *rig)
{
    return pde_align_up(2u * (size_t)rig->camera.width * (size_t)rig->camera.height *
                        sizeof(pde_real));
}

/* Chebyshev coefficients of a(b) per projector column */
#define TRI_CHEB 9

static size_t col_bytes(const pde_rig *rig)
{
    return pde_lens_is_pinhole(&rig->projector)
               ? 0u
               : pde_align_up(TRI_CHEB * (size_t)rig->projector.width * sizeof(pde_real));
}

/* The camera's ray table is built from exact rays on a coarse grid of nodes every
 * node_step px (and one node beyond each border), interpolated by tensor-product cubic
 * Lagrange polynomials through the 4 x 4 nodes round each cell of that size. The
 * interpolation error of a smooth distortion peaks at a cell's centre (the cubic's
 * node polynomial (t+1)t(t-1)(t-2) is largest there), so each cell is checked there
 * against the exact ray: a cell off by more than TRI_CELL_TOL_PX, or with a node that
 * cannot be undistorted, is filled pixel by pixel with pde_lens_undistort instead.
 * In double each interpolated ray then takes one Newton step (polish_rays). The bounds
 * (pdecore/tri.h: 1e-9 px in double, 1e-3 px in float, where the lens compresses the image by at most 5x) are checked on every pixel of
 * strongly distorting rigs by tests/pdecore/test_tri.c. */
#define TRI_NODE 16 /* at most; a camera of fx px is sampled every fx / 87.5 px (16 at
                       fx = 1400), so a cell spans the same angle whatever the sensor */
#define TRI_CELL_TOL_PX (PDE_REAL_IS_FLOAT ? PDE_R(2.5e-4) : PDE_R(1e-4))

static int node_step(const pde_lens *cam)
{
    const pde_real f = cam->fx < cam->fy ? cam->fx : cam->fy;
    const int g = (int)(f * PDE_R(16) / PDE_R(1400));
    return g < 2 ? 2 : g > TRI_NODE ? TRI_NODE : g;
}

static int node_cells(int n, int g)
{
    return (n + g - 1) / g;
}

static size_t node_bytes(const pde_rig *rig)
{
    if (pde_lens_is_pinhole(&rig->camera)) {
        return 0u;
    }
    const int g = node_step(&rig->camera);
    const size_t nx = (size_t)node_cells(rig->camera.width, g) + 3u;
    const size_t ny = (size_t)node_cells(rig->camera.height, g) + 3u;
    const size_t cells = (nx - 3u) * (ny - 3u);
    /* nodes (x, y), one interpolated node row (x, y), a flag per cell */
    return pde_align_up(2u * nx * ny * sizeof(pde_real)) + pde_align_up(2u * nx * sizeof(pde_real)) +
           pde_align_up(cells);
}

/* pde_lens_undistort, then in float one more Newton step: its tolerance (5e-7 in
 * normalised units, 7e-4 px at fx = 1400) would otherwise be most of the bound */
static int undistort_exact(const pde_lens *cam, pde_real u, pde_real v, pde_real *x, pde_real *y)
{
    int err = pde_lens_undistort(cam, u, v, x, y);
    if (err || !PDE_REAL_IS_FLOAT) {
        return err;
    }
    pde_real dx, dy, J[4];
    pde_lens_distort_jac(cam, *x, *y, &dx, &dy, J);
    const pde_real ex = dx - (u - cam->cx) / cam->fx, ey = dy - (v - cam->cy) / cam->fy;
    const pde_real det = J[0] * J[3] - J[1] * J[2];
    *x -= (J[3] * ex - J[1] * ey) / det;
    *y -= (-J[2] * ex + J[0] * ey) / det;
    return 0;
}

/* cubic Lagrange weights of the nodes at -1, 0, 1, 2 for 0 <= s < 1 */
static void cubic_weights(pde_real s, pde_real w[4])
{
    const pde_real sm1 = s - PDE_R(1), sm2 = s - PDE_R(2), sp1 = s + PDE_R(1);
    w[0] = -s * sm1 * sm2 / PDE_R(6);
    w[1] = sp1 * sm1 * sm2 / PDE_R(2);
    w[2] = -sp1 * s * sm2 / PDE_R(2);
    w[3] = sp1 * s * sm1 / PDE_R(6);
}

/* One Newton step on the interpolated rays of pixels i0..i1-1 of row j: from within
 * TRI_CELL_TOL_PX it lands within (1e-4 px)^2 |D''/2D'| of the root, far below the
 * double build's 1e-13 of pde_lens_undistort (the float build's interpolation is
 * already below its own rounding) */
static void polish_rays(const pde_lens *cam, int j, int i0, int i1, pde_real *ox, pde_real *oy)
{
    const pde_real ty = ((pde_real)j - cam->cy) / cam->fy, ifx = PDE_R(1) / cam->fx;
    for (int i = i0; i < i1; i++) {
        pde_real dx, dy, J[4];
        pde_lens_distort_jac(cam, ox[i], oy[i], &dx, &dy, J);
        const pde_real ex = dx - ((pde_real)i - cam->cx) * ifx, ey = dy - ty;
        const pde_real idet = PDE_R(1) / (J[0] * J[3] - J[1] * J[2]);
        ox[i] -= (J[3] * ex - J[1] * ey) * idet;
        oy[i] -= (J[0] * ey - J[2] * ex) * idet;
    }
}

/* cells (cx x cy flags, 1 = within the bound) next to a failed one fail too: towards a
 * fold of the lens the error may grow fast (2 marks a failed cell while dilating) */
static void fail_neighbours(uint8_t *cell_ok, int cx, int cy)
{
    for (size_t q = 0; q < (size_t)cx * (size_t)cy; q++) {
        cell_ok[q] = cell_ok[q] ? 1u : 2u;
    }
    for (int r = 0; r < cy; r++) {
        for (int c = 0; c < cx; c++) {
            if (cell_ok[(size_t)r * (size_t)cx + (size_t)c] != 2u) {
                continue;
            }
            for (int b = r > 0 ? r - 1 : 0; b <= r + 1 && b < cy; b++) {
                for (int a = c > 0 ? c - 1 : 0; a <= c + 1 && a < cx; a++) {
                    uint8_t *o = &cell_ok[(size_t)b * (size_t)cx + (size_t)a];
                    *o = *o == 1u ? 0u : *o;
                }
            }
        }
    }
    for (size_t q = 0; q < (size_t)cx * (size_t)cy; q++) {
        cell_ok[q] = cell_ok[q] == 1u ? 1u : 0u;
    }
}

/* the ray of every camera pixel into rx, ry (NaN: none); mem: node_bytes(rig) */
static void build_rays(const pde_lens *cam, pde_real *rx, pde_real *ry, void *mem, size_t *fallback)
{
    const int W = cam->width, H = cam->height;
    const pde_real nan = pde_nan();
    if (pde_lens_is_pinhole(cam)) {
        /* exactly what pde_lens_undistort returns for a pinhole */
        for (int j = 0; j < H; j++) {
            const pde_real y = ((pde_real)j - cam->cy) / cam->fy;
            for (int i = 0; i < W; i++) {
                size_t k = (size_t)j * (size_t)W + (size_t)i;
                rx[k] = ((pde_real)i - cam->cx) / cam->fx;
                ry[k] = y;
            }
        }
        return;
    }
    const int G = node_step(cam);
    const int cx = node_cells(W, G), cy = node_cells(H, G);
    const int nx = cx + 3, ny = cy + 3;
    pde_real *node_x = (pde_real *)mem;
    pde_real *node_y = node_x + (size_t)nx * (size_t)ny;
    uint8_t *m8 = (uint8_t *)mem;
    pde_real *row_x = (pde_real *)(void *)(m8 + pde_align_up(2u * (size_t)nx * (size_t)ny * sizeof(pde_real)));
    pde_real *row_y = row_x + nx;
    uint8_t *cell_ok = (uint8_t *)row_x + pde_align_up(2u * (size_t)nx * sizeof(pde_real));
    /* node (k, l) sits at pixel ((k - 1) G, (l - 1) G) */
    for (int l = 0; l < ny; l++) {
        for (int k = 0; k < nx; k++) {
            pde_real x, y;
            size_t q = (size_t)l * (size_t)nx + (size_t)k;
            if (undistort_exact(cam, (pde_real)((k - 1) * G), (pde_real)((l - 1) * G), &x,
                                   &y) == 0) {
                node_x[q] = x;
                node_y[q] = y;
            } else {
                node_x[q] = node_y[q] = nan;
            }
        }
    }
    pde_real wc[4];
    cubic_weights((pde_real)(G / 2) / (pde_real)G, wc); /* the cell centre checked below */
    const pde_real tol_x = TRI_CELL_TOL_PX / cam->fx, tol_y = TRI_CELL_TOL_PX / cam->fy;
    for (int r = 0; r < cy; r++) {
        for (int c = 0; c < cx; c++) {
            pde_real x = PDE_R(0), y = PDE_R(0);
            for (int b = 0; b < 4; b++) {
                for (int a = 0; a < 4; a++) {
                    size_t q = (size_t)(r + b) * (size_t)nx + (size_t)(c + a);
                    x += wc[b] * wc[a] * node_x[q];
                    y += wc[b] * wc[a] * node_y[q];
                }
            }
            pde_real ex, ey;
            bool ok = pde_isfinite(x) && pde_isfinite(y) &&
                      undistort_exact(cam, (pde_real)(c * G + (G / 2)),
                                         (pde_real)(r * G + (G / 2)), &ex, &ey) == 0 &&
                      pde_fabs(ex - x) <= tol_x && pde_fabs(ey - y) <= tol_y;
            cell_ok[(size_t)r * (size_t)cx + (size_t)c] = ok ? 1u : 0u;
        }
    }
    fail_neighbours(cell_ok, cx, cy);
    pde_real wh[TRI_NODE][4];
    for (int s = 0; s < G; s++) {
        cubic_weights((pde_real)s / (pde_real)G, wh[s]);
    }
    for (int j = 0; j < H; j++) {
        const int r = j / G;
        const pde_real *wv = wh[j - r * G];
        for (int k = 0; k < nx; k++) {
            pde_real x = PDE_R(0), y = PDE_R(0);
            for (int b = 0; b < 4; b++) {
                size_t q = (size_t)(r + b) * (size_t)nx + (size_t)k;
                x += wv[b] * node_x[q];
                y += wv[b] * node_y[q];
            }
            row_x[k] = x;
            row_y[k] = y;
        }
        const uint8_t *ok = cell_ok + (size_t)r * (size_t)cx;
        pde_real *ox = rx + (size_t)j * (size_t)W, *oy = ry + (size_t)j * (size_t)W;
        for (int c = 0; c < cx; c++) {
            const int i0 = c * G, i1 = i0 + G < W ? i0 + G : W;
            if (ok[c]) {
                const pde_real *px = row_x + c, *py = row_y + c;
                for (int i = i0; i < i1; i++) {
                    const pde_real *w = wh[i - i0];
                    ox[i] = w[0] * px[0] + w[1] * px[1] + w[2] * px[2] + w[3] * px[3];
                    oy[i] = w[0] * py[0] + w[1] * py[1] + w[2] * py[2] + w[3] * py[3];
                }
                if (!PDE_REAL_IS_FLOAT) {
                    polish_rays(cam, j, i0, i1, ox, oy);
                }
                continue;
            }
            *fallback += (size_t)(i1 - i0);
            for (int i = i0; i < i1; i++) {
                pde_real x, y;
                if (undistort_exact(cam, (pde_real)i, (pde_real)j, &x, &y) == 0) {
                    ox[i] = x;
                    oy[i] = y;
                } else {
                    ox[i] = oy[i] = nan;
                }
            }
        }
    }
}

/* A distorting projector's depth table (pdecore/tri.h), in the vector builds only (the
 * MCUs keep the exact solve): along the ray of a camera pixel the undistorted projector
 * point moves on a line, pb = m pa + q, and the decoded column fixes pa through
 * Dx(pa, m pa + q) = xd = (u - cx) / fx. pa(xd) - xd is smooth and small (the lens's
 * correction), so it is stored as a polynomial of degree ddeg <= TRI_DDEG in s, xd's
 * position in the projector's columns scaled to [-1, 1] (interpolated at Chebyshev
 * points, cut where the dropped terms are below TRI_DTAB_CUT of the bound, stored as
 * monomials), for every node of a camera grid every dstep rows (the ray table's step,
 * rounded to whole vectors) and TRI_DWIDE dstep columns. A pixel's coefficients are
 * cubic in its row between the 4 node rows round it and linear along the row between
 * the 2 node columns; every cell is checked at its centre at TRI_DN + 1 columns against
 * the exact root, and a cell off by more than TRI_DTAB_TOL_PX (or next to one) is
 * solved exactly instead (depth_fallback_px). */
#if defined(__SSE2__) || defined(__ARM_NEON)
#define TRI_DTAB 1
#else
#define TRI_DTAB 0
#endif
#define TRI_DDEG (PDE_REAL_IS_FLOAT ? 7 : 8)
#define TRI_DWIDE 2 /* a cell is TRI_DWIDE times as wide as it is high */
#define TRI_DTAB_TOL_PX (PDE_REAL_IS_FLOAT ? PDE_R(5e-4) : PDE_R(1e-4))
#define TRI_DTAB_CUT (PDE_REAL_IS_FLOAT ? PDE_R(0.5) : PDE_R(0.125))

static int dtab_step(const pde_lens *cam)
{
    const int g = node_step(cam) & ~3; /* whole vectors of 4 floats or 2 doubles */
    return g < 4 ? 4 : g;
}

static size_t dtab_bytes(const pde_rig *rig)
{
    if (!TRI_DTAB || pde_lens_is_pinhole(&rig->projector)) {
        return 0u;
    }
    const int g = dtab_step(&rig->camera);
    const size_t cx = (size_t)node_cells(rig->camera.width, TRI_DWIDE * g), cy = (size_t)node_cells(rig->camera.height, g);
    return pde_align_up((cx + 1u) * (cy + 3u) * (TRI_DDEG + 1u) * sizeof(pde_real)) + pde_align_up(cx * cy);
}

size_t pde_tri_workspace_size(const pde_rig *rig)
{
    if (pde_rig_check(rig) != 0) {
        return 0;
    }
    return ray_bytes(rig) + node_bytes(rig) + col_bytes(rig) + dtab_bytes(rig);
}

/* The normalised projector a with fx Dx(a, b) + cx = u, b fixed (1D Newton). */
static int column_at(const pde_lens *p, pde_real u, pde_real b, pde_real *a_out)
{
    const pde_real tol = PDE_REAL_IS_FLOAT ? PDE_R(2e-3) : PDE_R(1e-10);
    pde_real a = (u - p->cx) / p->fx;
    for (int it = 0; it < 40; it++) {
        pde_real xd, yd, J[4];
        pde_lens_distort_jac(p, a, b, &xd, &yd, J);
        pde_real f = p->fx * xd + p->cx - u;
        if (pde_fabs(f) <= tol) {
            *a_out = a;
            return 0;
        }
        if (!(J[0] > PDE_R(0.05))) {
            return PDE_ECONV;
        }
        a -= f / (p->fx * J[0]);
    }
    return PDE_ECONV;
}

static void build_dtab(pde_tri *t, void *mem);

int pde_tri_init(pde_tri *t, const pde_rig *rig, void *work, size_t work_bytes)
{
    if (t == NULL) {
        return PDE_EINVAL;
    }
    int err = pde_rig_check(rig);
    if (err) {
        return err;
    }
    const size_t need = pde_tri_workspace_size(rig);
    if (work == NULL || work_bytes < need) {
        return PDE_ENOSPC;
    }
    if (((uintptr_t)work & (PDE_ALIGN - 1u)) != 0u) {
        return PDE_EINVAL;
    }
    pde_memset(t, 0, sizeof *t);
    t->width = rig->camera.width;
    t->height = rig->camera.height;
    t->proj_width = rig->projector.width;
    t->proj_height = rig->projector.height;
    for (int i = 0; i < 9; i++) {
        t->R[i] = rig->R[i];
    }
    for (int i = 0; i < 3; i++) {
        t->t[i] = rig->t[i];
    }
    t->cam = rig->camera;
    t->proj = rig->projector;
    t->pinhole = pde_lens_is_pinhole(&rig->projector);
    t->tol_px = PDE_REAL_IS_FLOAT ? PDE_R(1e-3) : PDE_R(1e-9);
    /* one Newton step from a residual e leaves about e^2 |F''/2F'| ~ e^2 / 100 px */
    t->quad_px = PDE_REAL_IS_FLOAT ? PDE_R(1e-3) : PDE_R(1e-4);
    t->ifx = PDE_R(1) / rig->projector.fx;
    t->max_iter = 8;
    t->rays = (pde_real *)work;
    const size_t n = (size_t)t->width * (size_t)t->height;
    build_rays(&rig->camera, t->rays, t->rays + n, (uint8_t *)work + ray_bytes(rig), &t->ray_fallback_px);
    if (t->pinhole) {
        return 0;
    }
    /* the span of the projector's rows in undistorted b, from its border */
    const pde_lens *p = &rig->projector;
    pde_real bmin = PDE_REAL_MAX, bmax = -PDE_REAL_MAX;
    const int steps = 64;
    for (int s = 0; s <= steps; s++) {
        pde_real fu = PDE_R(-0.5) + (pde_real)p->width * (pde_real)s / (pde_real)steps;
        pde_real fv = PDE_R(-0.5) + (pde_real)p->height * (pde_real)s / (pde_real)steps;
        const pde_real pu[4] = {fu, fu, PDE_R(-0.5), (pde_real)p->width - PDE_R(0.5)};
        const pde_real pv[4] = {PDE_R(-0.5), (pde_real)p->height - PDE_R(0.5), fv, fv};
        for (int e = 0; e < 4; e++) {
            pde_real x, y;
            err = pde_lens_undistort(p, pu[e], pv[e], &x, &y);
            if (err) {
                return PDE_ECONV;
            }
            bmin = pde_fmin(bmin, y);
            bmax = pde_fmax(bmax, y);
        }
    }
    t->bm = PDE_R(0.5) * (bmin + bmax);
    t->bh = pde_fmax(PDE_R(0.5) * (bmax - bmin), PDE_R(1e-3));
    t->ibh = PDE_R(1) / t->bh;
    t->cols = (pde_real *)(void *)((uint8_t *)work + ray_bytes(rig) + node_bytes(rig));
    /* a(b) of each column interpolated at the Chebyshev nodes of [bm - bh, bm + bh] */
    pde_real cosk[TRI_CHEB][TRI_CHEB];
    for (int j = 0; j < TRI_CHEB; j++) {
        for (int m = 0; m < TRI_CHEB; m++) {
            cosk[j][m] = pde_cos(PDE_PI * (pde_real)j * ((pde_real)m + PDE_R(0.5)) / (pde_real)TRI_CHEB);
        }
    }
    for (int c = 0; c < p->width; c++) {
        pde_real a[TRI_CHEB];
        for (int m = 0; m < TRI_CHEB; m++) {
            err = column_at(p, (pde_real)c, t->bm + t->bh * cosk[1][m], &a[m]);
            if (err) {
                return err;
            }
        }
        pde_real *q = t->cols + TRI_CHEB * c;
        for (int j = 0; j < TRI_CHEB; j++) {
            pde_real sum = PDE_R(0);
            for (int m = 0; m < TRI_CHEB; m++) {
                sum += a[m] * cosk[j][m];
            }
            q[j] = sum * PDE_R(2) / (pde_real)TRI_CHEB;
        }
        q[0] *= PDE_R(0.5);
    }
    build_dtab(t, (uint8_t *)work + ray_bytes(rig) + node_bytes(rig) + col_bytes(rig));
    return 0;
}

/* the tabulated column surface: a at (sub-pixel column u, undistorted b): Clenshaw on
 * the interpolated coefficients of the two neighbouring columns */
static inline pde_real column_a(const pde_tri *t, pde_real u, pde_real b)
{
    int c0 = (int)u; /* truncation: the clamp and the extrapolation below cover u < 0 */
    c0 = c0 < 0 ? 0 : c0 > t->proj_width - 2 ? t->proj_width - 2 : c0;
    pde_real f = u - (pde_real)c0, s = (b - t->bm) * t->ibh;
    s = s < PDE_R(-1.2) ? PDE_R(-1.2) : s > PDE_R(1.2) ? PDE_R(1.2) : s;
    const pde_real *q0 = t->cols + TRI_CHEB * c0, *q1 = q0 + TRI_CHEB;
    pde_real b1 = PDE_R(0), b2 = PDE_R(0);
    for (int j = TRI_CHEB - 1; j >= 1; j--) {
        pde_real cj = q0[j] + f * (q1[j] - q0[j]);
        pde_real b0 = PDE_R(2) * s * b1 - b2 + cj;
        b2 = b1;
        b1 = b0;
    }
    return s * b1 - b2 + q0[0] + f * (q1[0] - q0[0]);
}

/* The depth Z along the ray (xn, yn, 1) lit by column u, and dZ/du. */
static inline bool solve(const pde_tri *t, pde_real xn, pde_real yn, pde_real u, pde_real *z_out,
                         pde_real *dzdu)
{
    const pde_real *R = t->R, *T = t->t;
    const pde_real fx = t->proj.fx, cx = t->proj.cx;
    const pde_real a0 = R[0] * xn + R[1] * yn + R[2];
    const pde_real a1 = R[3] * xn + R[4] * yn + R[5];
    const pde_real a2 = R[6] * xn + R[7] * yn + R[8];
    pde_real a = (u - cx) * t->ifx;
    pde_real den = a0 - a * a2;
    if (!(pde_fabs(den) > PDE_R(1e-9))) {
        return false;
    }
    pde_real z = (a * T[2] - T[0]) / den;
    if (t->pinhole) {
        *dzdu = (T[2] * a0 - T[0] * a2) * t->ifx / (den * den);
        *z_out = z;
        return z > PDE_R(0) && z * a2 + T[2] > PDE_R(0);
    }
    /* onto the ruled surface: the epipolar point's b picks the surface's a */
    for (int s = 0; s < 2; s++) {
        pde_real w = z * a2 + T[2];
        if (!(w > PDE_R(0))) {
            return false;
        }
        a = column_a(t, u, (z * a1 + T[1]) / w);
        den = a0 - a * a2;
        if (!(pde_fabs(den) > PDE_R(1e-9))) {
            return false;
        }
        z = (a * T[2] - T[0]) / den;
    }
    /* Newton on Z with the exact projector model. From the table's guess (within about
     * 1e-5 px) one step converges quadratically, so a residual below 1e-4 px is taken
     * with one step and no second evaluation; a poorer guess iterates to tol_px. */
    const pde_real da0 = a0 * T[2] - a2 * T[0], db0 = a1 * T[2] - a2 * T[1];
    for (int it = 0; it < t->max_iter; it++) {
        pde_real w = z * a2 + T[2];
        if (!(w > PDE_R(0)) || !(z > PDE_R(0))) {
            return false;
        }
        pde_real iw = PDE_R(1) / w;
        pde_real pa = (z * a0 + T[0]) * iw, pb = (z * a1 + T[1]) * iw;
        pde_real xd, yd, J[4];
        pde_lens_distort_jac(&t->proj, pa, pb, &xd, &yd, J);
        pde_real f = fx * xd + cx - u;
        pde_real fp = fx * (J[0] * da0 + J[1] * db0) * iw * iw;
        if (!(pde_fabs(fp) > PDE_R(0))) {
            return false;
        }
        pde_real af = pde_fabs(f);
        if (af <= t->tol_px) {
            *dzdu = PDE_R(1) / fp;
            *z_out = z;
            return true;
        }
        z -= f / fp;
        if (af <= t->quad_px) {
            *dzdu = PDE_R(1) / fp;
            *z_out = z;
            return z > PDE_R(0);
        }
    }
    return false;
}

int pde_tri_point(const pde_tri *t, pde_real cu, pde_real cv, pde_real u, pde_real X[3],
                  pde_real *dzdu)
{
    if (t == NULL || X == NULL) {
        return PDE_EINVAL;
    }
    if (!pde_isfinite(cu) || !pde_isfinite(cv) || !pde_isfinite(u)) {
        return PDE_EDOM;
    }
    pde_real xn, yn, z, g;
    int err = pde_lens_undistort(&t->cam, cu, cv, &xn, &yn);
    if (err) {
        return err == PDE_EDOM ? PDE_EDOM : PDE_ECONV;
    }
    if (!solve(t, xn, yn, u, &z, &g)) {
        return t->pinhole ? PDE_EDEGEN : PDE_ECONV;
    }
    X[0] = z * xn;
    X[1] = z * yn;
    X[2] = z;
    if (dzdu != NULL) {
        *dzdu = g;
    }
    return 0;
}

/* ---- the grid ---------------------------------------------------------------------- */

#define TRI_BLK 64

/* A pinhole projector's block of n pixels: Z = (a t2 - t0) / (R0.d - a R2.d). u: the
 * columns (NaN where invalid), su: sigma_u. Writes Z, X, Y, S (NaN where invalid),
 * returns the count of valid points. A NaN column or ray fails every comparison. */
#if defined(__SSE2__) || defined(__ARM_NEON)
/* In GCC's vector extensions (2 doubles or 4 floats per operation): the compiler will not
 * if-convert the floating-point selects of the plain loop by itself. */
#if PDE_REAL_IS_FLOAT
typedef float tri_v __attribute__((vector_size(16)));
typedef int32_t tri_m __attribute__((vector_size(16)));
#else
typedef double tri_v __attribute__((vector_size(16)));
typedef int64_t tri_m __attribute__((vector_size(16)));
#endif
#define TRI_VL ((int)(16 / sizeof(pde_real)))
#define TRI_SIMD 1
#else
#define TRI_SIMD 0
#endif

/* The pinhole solve's constants, out of the rig (locals: the outputs cannot alias them) */
typedef struct pin_consts {
    pde_real ifx, ocx, R0, R1, R2, R6, R7, R8, t0, t2;
} pin_consts;

static inline pin_consts pin_consts_of(const pde_tri *t)
{
    pin_consts c;
    c.ifx = PDE_R(1) / t->proj.fx;
    c.ocx = -t->proj.cx / t->proj.fx;
    c.R0 = t->R[0];
    c.R1 = t->R[1];
    c.R2 = t->R[2];
    c.R6 = t->R[6];
    c.R7 = t->R[7];
    c.R8 = t->R[8];
    c.t0 = t->t[0];
    c.t2 = t->t[2];
    return c;
}

#if TRI_SIMD
/* Z (NaN where the ray misses) and dZ/du of TRI_VL pixels; returns the valid lanes */
static inline __attribute__((always_inline)) tri_m pin_lanes(const pin_consts *c, tri_v xn, tri_v yn,
                                                             tri_v uu, tri_v vnan, tri_v *zz,
                                                             tri_v *g)
{
    tri_v a = uu * c->ifx + c->ocx;
    tri_v a0 = c->R0 * xn + c->R1 * yn + c->R2, a2 = c->R6 * xn + c->R7 * yn + c->R8;
    tri_v den = a0 - a * a2;
    tri_v inv = PDE_R(1) / den;
    tri_v z = (a * c->t2 - c->t0) * inv;
    *g = (c->t2 * a0 - c->t0 * a2) * inv * inv * c->ifx;
    tri_m ok = (z > PDE_R(0)) & (z * a2 + c->t2 > PDE_R(0)) & (den * den > PDE_R(1e-18));
    *zz = (tri_v)(((tri_m)z & ok) | ((tri_m)vnan & ~ok));
    return ok;
}
#endif

/* A distorting projector's TRI_VL pixels, without the column table. Along a pixel's
 * ray the undistorted projector point moves on a straight line (the ray's image),
 * pb = m pa + q, so the decoded column u fixes pa through one equation,
 * F(pa) = fx Dx(pa, m pa + q) + cx - u = 0. The guess is one fixed-point step of the
 * radial inverse, pa = xd (1 - e + e^2) with e = k1 r^2 + k2 r^4 + k3 r^6 at xd's
 * radius (within about 0.1 px of the root for the lenses of a pico projector); then
 * TRI_EPI_STEPS chord steps with F' at the guess (from so close a guess they converge
 * as fast as Newton's: the error shrinks by |F''/F'| times the guess's error per step),
 * the last one taken only from a residual below quad_px, which leaves far below tol_px. Z = (pa t2 - t0) /
 * (A0 - pa A2), A = R d. *redo: the lanes with a column and a ray that did not get
 * there (strong distortion, a line nearly along the columns); solve() takes them. */
#define TRI_EPI_STEPS 2

typedef struct dist_consts {
    pde_real R[9], T[3], fx, cx, ifx, d[5], e0, e1, quad;
    bool epipole; /* T2 != 0: every line passes through the epipole (e0, e1) */
} dist_consts;

static dist_consts dist_consts_of(const pde_tri *t)
{
    dist_consts c;
    for (int i = 0; i < 9; i++) {
        c.R[i] = t->R[i];
    }
    for (int i = 0; i < 3; i++) {
        c.T[i] = t->t[i];
    }
    for (int i = 0; i < 5; i++) {
        c.d[i] = t->proj.dist[i];
    }
    c.fx = t->proj.fx;
    c.cx = t->proj.cx;
    c.ifx = PDE_R(1) / t->proj.fx;
    c.quad = t->quad_px;
    const pde_real tn = pde_fabs(c.T[0]) + pde_fabs(c.T[1]) + pde_fabs(c.T[2]);
    c.epipole = pde_fabs(c.T[2]) > PDE_R(1e-3) * tn;
    c.e0 = c.epipole ? c.T[0] / c.T[2] : PDE_R(0);
    c.e1 = c.epipole ? c.T[1] / c.T[2] : PDE_R(0);
    return c;
}

#if TRI_SIMD
static inline __attribute__((always_inline)) tri_m dist_lanes(const dist_consts *c, tri_v xn, tri_v yn,
                                                              tri_v uu, tri_v vnan, tri_v *zz,
                                                              tri_v *g, tri_m *redo)
{
    const pde_real *R = c->R, *T = c->T, *d = c->d;
    const tri_v a0 = R[0] * xn + R[1] * yn + R[2];
    const tri_v a1 = R[3] * xn + R[4] * yn + R[5];
    const tri_v a2 = R[6] * xn + R[7] * yn + R[8];
    const tri_v m = (a1 * T[2] - T[1] * a2) / (a0 * T[2] - T[0] * a2);
    const tri_v q = c->epipole ? c->e1 - m * c->e0 : (a1 - m * a0) / a2;
    const tri_v xd = (uu - c->cx) * c->ifx, yd = m * xd + q;
    const tri_v rd2 = xd * xd + yd * yd;
    const tri_v e = rd2 * (d[0] + rd2 * (d[1] + rd2 * d[4]));
    tri_v pa = xd * (PDE_R(1) - e + e * e), f = uu, ifp = uu;
    for (int s = 0; s < TRI_EPI_STEPS; s++) {
        const tri_v x = pa, y = m * x + q;
        const tri_v r2 = x * x + y * y;
        const tri_v radial = PDE_R(1) + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
        const tri_v dx = x * radial + PDE_R(2) * d[2] * x * y + d[3] * (r2 + PDE_R(2) * x * x);
        if (s == 0) {
            /* d Dx / d pa along the line, dDx/dx + m dDx/dy, at the guess only (chord steps) */
            const tri_v dradial = d[0] + r2 * (PDE_R(2) * d[1] + PDE_R(3) * r2 * d[4]);
            const tri_v jx = radial + PDE_R(2) * x * x * dradial + PDE_R(2) * d[2] * y + PDE_R(6) * d[3] * x;
            const tri_v jy = PDE_R(2) * x * y * dradial + PDE_R(2) * d[2] * x + PDE_R(2) * d[3] * y;
            ifp = PDE_R(1) / (c->fx * (jx + m * jy));
        }
        f = c->fx * dx + c->cx - uu;
        pa -= f * ifp;
    }
    const tri_v den = a0 - pa * a2;
    const tri_v inv = PDE_R(1) / den;
    const tri_v z = (pa * T[2] - T[0]) * inv;
    *g = (T[2] * a0 - T[0] * a2) * inv * inv * ifp;
    const tri_v af = (tri_v)((tri_m)f & ~(tri_m)((tri_v){0} - (pde_real)-0.0));
    const tri_m have = (uu == uu) & (xn == xn);
    const tri_m ok = (af <= c->quad) & (z > PDE_R(0)) & (z * a2 + T[2] > PDE_R(0)) &
                     (den * den > PDE_R(1e-18)) & (ifp == ifp);
    *redo = have & ~ok;
    *zz = (tri_v)(((tri_m)z & ok) | ((tri_m)vnan & ~ok));
    return ok;
}
#endif

static size_t pin_block(const pde_tri *t, size_t i0, int n, const pde_real *restrict u,
                        const pde_real *restrict su, pde_real *restrict Z, pde_real *restrict X,
                        pde_real *restrict Y, pde_real *restrict S)
{
    const size_t np = (size_t)t->width * (size_t)t->height;
    const pde_real *restrict rx = t->rays + i0, *restrict ry = t->rays + np + i0;
    const pin_consts c = pin_consts_of(t);
    const pde_real ifx = c.ifx, ocx = c.ocx, R0 = c.R0, R1 = c.R1, R2 = c.R2, R6 = c.R6,
                   R7 = c.R7, R8 = c.R8, t0 = c.t0, t2 = c.t2;
    const pde_real nan = pde_nan();
    int valid = 0, i = 0;
#if TRI_SIMD
    const tri_v vnan = nan - (tri_v){0};
    for (; i + TRI_VL <= n; i += TRI_VL) {
        tri_v xn, yn, uu, s;
        __builtin_memcpy(&xn, rx + i, sizeof xn);
        __builtin_memcpy(&yn, ry + i, sizeof yn);
        __builtin_memcpy(&uu, u + i, sizeof uu);
        __builtin_memcpy(&s, su + i, sizeof s);
        tri_v g, zz;
        tri_m ok = pin_lanes(&c, xn, yn, uu, vnan, &zz, &g);
        tri_m gm = (tri_m)g & ~(tri_m)((tri_v){0} - (pde_real)-0.0); /* |g|: clear the sign */
        tri_v sg = (tri_v)gm * s;
        tri_v ss = (tri_v)(((tri_m)sg & ok) | ((tri_m)vnan & ~ok));
        tri_v xx = zz * xn, yy = zz * yn;
        __builtin_memcpy(Z + i, &zz, sizeof zz);
        __builtin_memcpy(X + i, &xx, sizeof xx);
        __builtin_memcpy(Y + i, &yy, sizeof yy);
        __builtin_memcpy(S + i, &ss, sizeof ss);
        for (int l = 0; l < TRI_VL; l++) {
            valid -= (int)ok[l];
        }
    }
#endif
    for (; i < n; i++) {
        pde_real xn = rx[i], yn = ry[i];
        pde_real a = u[i] * ifx + ocx;
        pde_real a0 = R0 * xn + R1 * yn + R2, a2 = R6 * xn + R7 * yn + R8;
        pde_real den = a0 - a * a2;
        pde_real inv = PDE_R(1) / den;
        pde_real z = (a * t2 - t0) * inv;
        pde_real g = (t2 * a0 - t0 * a2) * inv * inv * ifx;
        bool ok = z > PDE_R(0) && z * a2 + t2 > PDE_R(0) && den * den > PDE_R(1e-18);
        valid += ok;
        pde_real zz = ok ? z : nan;
        Z[i] = zz;
        X[i] = zz * xn;
        Y[i] = zz * yn;
        S[i] = ok ? pde_fabs(g) * su[i] : nan;
    }
    return (size_t)valid;
}

/* the block's columns and sigma_u from either decoder's output */
static void block_inputs(size_t i0, int n, const int32_t *xq, const pde_real *xr, const uint16_t *mq,
                         const pde_real *mr, pde_real k, pde_real floor_px, pde_real *u, pde_real *su)
{
    const pde_real nan = pde_nan(), q16 = PDE_R(1) / PDE_R(65536);
    for (int i = 0; i < n; i++) {
        size_t j = i0 + (size_t)i;
        u[i] = xq != NULL ? (xq[j] == INT32_MIN ? nan : (pde_real)xq[j] * q16) : xr[j];
    }
    for (int i = 0; i < n; i++) {
        size_t j = i0 + (size_t)i;
        pde_real m = mq != NULL ? (pde_real)mq[j] : mr != NULL ? mr[j] : PDE_R(0);
        su[i] = (mq != NULL || mr != NULL) && k > PDE_R(0) ? floor_px + k / m : floor_px;
    }
}

#if TRI_SIMD
typedef int32_t tri_iv __attribute__((vector_size(4 * TRI_VL)));
typedef uint16_t tri_hv __attribute__((vector_size(2 * TRI_VL)));

/* pin_block for the fx decoder's output, in one pass: the columns (Q16.16,
 * PDE_SL_X_INVALID where invalid) and sigma_u read in place, the outputs written in
 * place (X, Y, S may be NULL), no block buffers: the bytes the grid needs and no more. The same arithmetic as block_inputs +
 * pin_block, bit for bit. Returns the count of valid points. */
static size_t general_block(const pde_tri *t, size_t i0, int n, const int32_t *xq, const pde_real *xr,
                            const uint16_t *mq, const pde_real *mr, pde_real k, pde_real floor_px,
                            pde_real *Z, pde_real *X, pde_real *Y, pde_real *S);

/* The lanes' columns (NaN where invalid, as block_inputs: INT32_MIN * 2^-16 = -32768 px,
 * where a valid x is >= -1/2) and sigma_u, from n <= TRI_VL pixels of the fx decoder's
 * output from i (the lanes past n invalid; mq NULL when !use_m). */
static inline __attribute__((always_inline)) void fx_lanes_in(const int32_t *xq, const uint16_t *mq, size_t i,
                                                              int n, bool use_m, pde_real k, pde_real floor_px,
                                                              tri_v vnan, tri_v *uu, tri_v *s)
{
    tri_iv xi = {0};
    tri_hv mh = {0};
    if (n == TRI_VL) {
        __builtin_memcpy(&xi, xq + i, sizeof xi);
        if (use_m) {
            __builtin_memcpy(&mh, mq + i, sizeof mh);
        }
    } else {
        for (int l = 0; l < TRI_VL; l++) {
            xi[l] = l < n ? xq[i + (size_t)l] : INT32_MIN;
            mh[l] = l < n && use_m ? mq[i + (size_t)l] : (uint16_t)1;
        }
    }
    *s = use_m ? floor_px + k / __builtin_convertvector(mh, tri_v) : floor_px - (tri_v){0};
    tri_v u = __builtin_convertvector(xi, tri_v) * (PDE_R(1) / PDE_R(65536));
    const tri_m have = u != PDE_R(-32768);
    *uu = (tri_v)(((tri_m)u & have) | ((tri_m)vnan & ~have));
}

/* n <= TRI_VL rays from i (the lanes past n NaN) */
static inline __attribute__((always_inline)) void ray_lanes(const pde_real *rx, const pde_real *ry, int n,
                                                            tri_v vnan, tri_v *xn, tri_v *yn)
{
    if (n == TRI_VL) {
        __builtin_memcpy(xn, rx, sizeof *xn);
        __builtin_memcpy(yn, ry, sizeof *yn);
        return;
    }
    *xn = *yn = vnan;
    for (int l = 0; l < n; l++) {
        (*xn)[l] = rx[l];
        (*yn)[l] = ry[l];
    }
}

/* the last n < TRI_VL outputs from i, from small buffers (X, Y, S may be NULL) */
static void store_tail(size_t i, int n, const pde_real *zb, const pde_real *xb, const pde_real *yb,
                       const pde_real *sb, pde_real *Z, pde_real *X, pde_real *Y, pde_real *S)
{
    for (int l = 0; l < n; l++) {
        Z[i + (size_t)l] = zb[l];
        if (X != NULL) {
            X[i + (size_t)l] = xb[l];
        }
        if (Y != NULL) {
            Y[i + (size_t)l] = yb[l];
        }
        if (S != NULL) {
            S[i + (size_t)l] = sb[l];
        }
    }
}

/* The lanes' outputs, n <= TRI_VL of them from i (X, Y, S may be NULL) */
static inline __attribute__((always_inline)) void fx_lanes_out(size_t i, int n, tri_v zz, tri_v g, tri_m ok,
                                                               tri_v xn, tri_v yn, tri_v s, tri_v vnan,
                                                               pde_real *Z, pde_real *X, pde_real *Y,
                                                               pde_real *S)
{
    const tri_v xx = zz * xn, yy = zz * yn;
    tri_m gm = (tri_m)g & ~(tri_m)((tri_v){0} - (pde_real)-0.0); /* |g| */
    tri_v sg = (tri_v)gm * s;
    tri_v ss = (tri_v)(((tri_m)sg & ok) | ((tri_m)vnan & ~ok));
    if (n == TRI_VL) {
        __builtin_memcpy(Z + i, &zz, sizeof zz);
        if (X != NULL) {
            __builtin_memcpy(X + i, &xx, sizeof xx);
        }
        if (Y != NULL) {
            __builtin_memcpy(Y + i, &yy, sizeof yy);
        }
        if (S != NULL) {
            __builtin_memcpy(S + i, &ss, sizeof ss);
        }
        return;
    }
    pde_real zb[TRI_VL], xb[TRI_VL], yb[TRI_VL], sb[TRI_VL];
    __builtin_memcpy(zb, &zz, sizeof zb);
    __builtin_memcpy(xb, &xx, sizeof xb);
    __builtin_memcpy(yb, &yy, sizeof yb);
    __builtin_memcpy(sb, &ss, sizeof sb);
    store_tail(i, n, zb, xb, yb, sb, Z, X, Y, S);
}

/* the lanes a vector solve handed back (redo), through solve(): out of line, so that
 * the common case (none) keeps its vectors in registers */
typedef struct tri_lanes {
    tri_v z, g;
    tri_m ok;
} tri_lanes;

static __attribute__((noinline)) tri_lanes redo_solve(const pde_tri *t, tri_v xn, tri_v yn, tri_v uu,
                                                      tri_m redo, tri_lanes r)
{
    for (int l = 0; l < TRI_VL; l++) {
        pde_real zl, gl;
        if (redo[l] && solve(t, xn[l], yn[l], uu[l], &zl, &gl)) {
            r.z[l] = zl;
            r.g[l] = gl;
            r.ok[l] = -1;
        }
    }
    return r;
}

static inline __attribute__((always_inline)) void redo_lanes(const pde_tri *t, tri_v xn, tri_v yn,
                                                             tri_v uu, tri_m redo, tri_v *zz,
                                                             tri_v *g, tri_m *ok)
{
    uint64_t any[2];
    __builtin_memcpy(any, &redo, sizeof any);
    if ((any[0] | any[1]) != 0u) {
        tri_lanes r = {*zz, *g, *ok};
        r = redo_solve(t, xn, yn, uu, redo, r);
        *zz = r.z;
        *g = r.g;
        *ok = r.ok;
    }
}

static size_t dtab_fx(const pde_tri *t, size_t i_begin, size_t n, const int32_t *xq, const uint16_t *mq,
                      pde_real k, pde_real floor_px, pde_real *Z, pde_real *X, pde_real *Y, pde_real *S);

static size_t pin_fx(const pde_tri *t, size_t i_begin, size_t n, const int32_t *restrict xq,
                     const uint16_t *restrict mq, pde_real k, pde_real floor_px, pde_real *restrict Z,
                     pde_real *restrict X, pde_real *restrict Y, pde_real *restrict S)
{
    if (t->dtab != NULL) {
        return dtab_fx(t, i_begin, n, xq, mq, k, floor_px, Z, X, Y, S);
    }
    const size_t np = (size_t)t->width * (size_t)t->height;
    const pde_real *restrict rx = t->rays, *restrict ry = t->rays + np;
    const pin_consts c = pin_consts_of(t);
    const dist_consts dc = dist_consts_of(t);
    const bool use_m = mq != NULL && k > PDE_R(0);
    const tri_v vnan = pde_nan() - (tri_v){0};
    size_t i = i_begin;
    tri_m nvalid = {0};
    for (; i + TRI_VL <= n; i += TRI_VL) {
        tri_v xn, yn, s, uu;
        ray_lanes(rx + i, ry + i, TRI_VL, vnan, &xn, &yn);
        fx_lanes_in(xq, mq, i, TRI_VL, use_m, k, floor_px, vnan, &uu, &s);
        tri_v g, zz;
        tri_m ok;
        if (t->pinhole) {
            ok = pin_lanes(&c, xn, yn, uu, vnan, &zz, &g);
        } else {
            tri_m redo;
            ok = dist_lanes(&dc, xn, yn, uu, vnan, &zz, &g, &redo);
            redo_lanes(t, xn, yn, uu, redo, &zz, &g, &ok);
        }
        fx_lanes_out(i, TRI_VL, zz, g, ok, xn, yn, s, vnan, Z, X, Y, S);
        nvalid -= ok;
    }
    size_t valid = 0;
    for (int l = 0; l < TRI_VL; l++) {
        valid += (size_t)nvalid[l];
    }
    if (i < n) {
        pde_real ub[TRI_VL], sub[TRI_VL], zb[TRI_VL], xb[TRI_VL], yb[TRI_VL], sb[TRI_VL];
        const int m = (int)(n - i);
        if (t->pinhole) {
            block_inputs(i, m, xq, NULL, mq, NULL, k, floor_px, ub, sub);
            valid += pin_block(t, i, m, ub, sub, zb, xb, yb, sb);
        } else {
            valid += general_block(t, i, m, xq, NULL, mq, NULL, k, floor_px, zb, xb, yb, sb);
        }
        store_tail(i, m, zb, xb, yb, sb, Z, X, Y, S);
    }
    return valid;
}
#endif

/* A distorting projector's pixels, TRI_LANES at a time in lockstep: solve() is one long
 * chain of dependent divisions, so independent pixels are interleaved stage by stage
 * (the table's guess, one Newton step); a pixel whose residual was not yet small
 * enough for that one step, or that failed a check, goes through solve() itself. */
#define TRI_LANES 8

/* The pde_real decoder's path (and a target without vectors): dist_lanes' arithmetic,
 * operation for operation, TRI_LANES gathered pixels at a time. */
static int solve_lanes(const pde_tri *t, const dist_consts *c, int n, const pde_real *xn,
                       const pde_real *yn, const pde_real *u, pde_real *z, pde_real *g, bool *ok)
{
    const pde_real *R = c->R, *T = c->T, *d = c->d;
    int redo = 0;
    for (int l = 0; l < n; l++) {
        const pde_real a0 = R[0] * xn[l] + R[1] * yn[l] + R[2];
        const pde_real a1 = R[3] * xn[l] + R[4] * yn[l] + R[5];
        const pde_real a2 = R[6] * xn[l] + R[7] * yn[l] + R[8];
        const pde_real m = (a1 * T[2] - T[1] * a2) / (a0 * T[2] - T[0] * a2);
        const pde_real q = c->epipole ? c->e1 - m * c->e0 : (a1 - m * a0) / a2;
        const pde_real xd = (u[l] - c->cx) * c->ifx, yd = m * xd + q;
        const pde_real rd2 = xd * xd + yd * yd;
        const pde_real e = rd2 * (d[0] + rd2 * (d[1] + rd2 * d[4]));
        pde_real pa = xd * (PDE_R(1) - e + e * e), f = u[l], ifp = u[l];
        for (int s = 0; s < TRI_EPI_STEPS; s++) {
            const pde_real x = pa, y = m * x + q;
            const pde_real r2 = x * x + y * y;
            const pde_real radial = PDE_R(1) + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
            const pde_real dx = x * radial + PDE_R(2) * d[2] * x * y + d[3] * (r2 + PDE_R(2) * x * x);
            if (s == 0) {
                const pde_real dradial = d[0] + r2 * (PDE_R(2) * d[1] + PDE_R(3) * r2 * d[4]);
                const pde_real jx = radial + PDE_R(2) * x * x * dradial + PDE_R(2) * d[2] * y + PDE_R(6) * d[3] * x;
                const pde_real jy = PDE_R(2) * x * y * dradial + PDE_R(2) * d[2] * x + PDE_R(2) * d[3] * y;
                ifp = PDE_R(1) / (c->fx * (jx + m * jy));
            }
            f = c->fx * dx + c->cx - u[l];
            pa -= f * ifp;
        }
        const pde_real den = a0 - pa * a2;
        const pde_real inv = PDE_R(1) / den;
        const pde_real zz = (pa * T[2] - T[0]) * inv;
        const bool good = pde_fabs(f) <= c->quad && zz > PDE_R(0) && zz * a2 + T[2] > PDE_R(0) &&
                          den * den > PDE_R(1e-18) && ifp == ifp;
        z[l] = zz;
        g[l] = (T[2] * a0 - T[0] * a2) * inv * inv * ifp;
        ok[l] = good || solve(t, xn[l], yn[l], u[l], &z[l], &g[l]);
        redo += !good;
    }
    return redo;
}

static size_t general_block(const pde_tri *t, size_t i0, int n, const int32_t *xq, const pde_real *xr,
                            const uint16_t *mq, const pde_real *mr, pde_real k, pde_real floor_px,
                            pde_real *Z, pde_real *X, pde_real *Y, pde_real *S)
{
    const size_t np = (size_t)t->width * (size_t)t->height;
    const pde_real *rx = t->rays, *ry = t->rays + np;
    pde_real u[TRI_BLK], su[TRI_BLK];
    const dist_consts dc = dist_consts_of(t);
    block_inputs(i0, n, xq, xr, mq, mr, k, floor_px, u, su);
    const pde_real nan = pde_nan();
    size_t valid = 0;
    for (int j = 0; j < n; j++) {
        Z[j] = X[j] = Y[j] = S[j] = nan;
    }
    /* gather the block's pixels that have a column and a ray */
    int idx[TRI_BLK], m = 0;
    for (int j = 0; j < n; j++) {
        size_t i = i0 + (size_t)j;
        if (pde_isfinite(u[j]) && pde_isfinite(rx[i])) {
            idx[m++] = j;
        }
    }
    for (int l0 = 0; l0 < m; l0 += TRI_LANES) {
        int nl = m - l0 < TRI_LANES ? m - l0 : TRI_LANES;
        pde_real xn[TRI_LANES], yn[TRI_LANES], uu[TRI_LANES], z[TRI_LANES], g[TRI_LANES];
        bool ok[TRI_LANES];
        for (int l = 0; l < nl; l++) {
            size_t i = i0 + (size_t)idx[l0 + l];
            xn[l] = rx[i];
            yn[l] = ry[i];
            uu[l] = u[idx[l0 + l]];
        }
        solve_lanes(t, &dc, nl, xn, yn, uu, z, g, ok);
        for (int l = 0; l < nl; l++) {
            if (ok[l]) {
                int j = idx[l0 + l];
                valid++;
                Z[j] = z[l];
                X[j] = z[l] * xn[l];
                Y[j] = z[l] * yn[l];
                S[j] = pde_fabs(g[l]) * su[j];
            }
        }
    }
    return valid;
}

/* ---- the distorting projector's depth table (TRI_DTAB, above) ---------------------- */
#if TRI_DTAB

/* the line pb = m pa + q of the projector's undistorted plane on which it sees the ray
 * (xn, yn, 1) (the scalar form of dist_lanes' first lines); false when there is none */
static bool ray_line(const dist_consts *c, pde_real xn, pde_real yn, pde_real *m, pde_real *q)
{
    const pde_real *R = c->R, *T = c->T;
    const pde_real a0 = R[0] * xn + R[1] * yn + R[2];
    const pde_real a1 = R[3] * xn + R[4] * yn + R[5];
    const pde_real a2 = R[6] * xn + R[7] * yn + R[8];
    *m = (a1 * T[2] - T[1] * a2) / (a0 * T[2] - T[0] * a2);
    *q = c->epipole ? c->e1 - *m * c->e0 : (a1 - *m * a0) / a2;
    return pde_isfinite(*m) && pde_isfinite(*q);
}

/* The exact root: pa on the line with Dx(pa, m pa + q) = xd, by Newton from the radial
 * inverse's guess (dist_lanes'). Returns dDx/dpa along the line there, or 0 when it
 * does not converge. */
static pde_real line_root(const pde_lens *p, pde_real m, pde_real q, pde_real xd, pde_real *pa)
{
    const pde_real tol = PDE_REAL_IS_FLOAT ? PDE_R(3e-7) : PDE_R(1e-15), *k = p->dist;
    const pde_real yd = m * xd + q, rd2 = xd * xd + yd * yd;
    const pde_real e = rd2 * (k[0] + rd2 * (k[1] + rd2 * k[4]));
    pde_real a = xd * (PDE_R(1) - e + e * e);
    for (int it = 0; it < 16; it++) {
        pde_real dx, dy, J[4];
        pde_lens_distort_jac(p, a, m * a + q, &dx, &dy, J);
        const pde_real d = J[0] + m * J[1], f = dx - xd;
        if (!(d > PDE_R(0.05))) {
            return PDE_R(0);
        }
        a -= f / d;
        if (pde_fabs(f) <= tol) {
            *pa = a;
            return d;
        }
    }
    return PDE_R(0);
}

#define TRI_DN (TRI_DDEG + 1)

/* The Chebyshev coefficients in s of pa - xd on the ray (xn, yn, 1), from the exact
 * roots at the TRI_DN Chebyshev points; NaN when a root or the ray is missing. cosk:
 * cos(pi j (i + 1/2) / TRI_DN). */
static void dtab_node(const pde_tri *t, const dist_consts *c, pde_real xn, pde_real yn,
                      const pde_real cosk[TRI_DN][TRI_DN], pde_real *ch)
{
    pde_real del[TRI_DN], m, q, pa;
    bool ok = pde_isfinite(xn) && pde_isfinite(yn) && ray_line(c, xn, yn, &m, &q);
    for (int i = 0; i < TRI_DN && ok; i++) {
        const pde_real xd = t->dxm + cosk[1][i] / t->dixh;
        ok = line_root(&t->proj, m, q, xd, &pa) > PDE_R(0);
        del[i] = pa - xd;
    }
    for (int j = 0; j < TRI_DN; j++) {
        pde_real sum = PDE_R(0);
        for (int i = 0; i < TRI_DN; i++) {
            sum += del[i] * cosk[j][i];
        }
        ch[j] = ok ? sum * PDE_R(2) / (pde_real)TRI_DN : pde_nan();
    }
    ch[0] *= PDE_R(0.5);
}

/* the Chebyshev series ch (TRI_DN terms) cut after degree deg, as monomials in place
 * (zero above deg): T_{j+1} = 2 s T_j - T_{j-1} */
static void dtab_monomials(pde_real *ch, int deg)
{
    pde_real coef[TRI_DN], tp[TRI_DN] = {PDE_R(1)}, tc[TRI_DN] = {PDE_R(0), PDE_R(1)};
    for (int d = 0; d < TRI_DN; d++) {
        coef[d] = ch[0] * tp[d] + ch[1] * tc[d];
    }
    for (int j = 2; j <= deg; j++) {
        pde_real tn[TRI_DN];
        for (int d = 0; d < TRI_DN; d++) {
            tn[d] = (d > 0 ? PDE_R(2) * tc[d - 1] : PDE_R(0)) - tp[d];
            coef[d] += ch[j] * tn[d];
        }
        for (int d = 0; d < TRI_DN; d++) {
            tp[d] = tc[d];
            tc[d] = tn[d];
        }
    }
    for (int d = 0; d < TRI_DN; d++) {
        ch[d] = d <= deg ? coef[d] : PDE_R(0);
    }
}

/* node column kk's coefficients at a pixel row, cubic between the node rows r..r+3
 * (pixel rows (r - 1) g .. (r + 2) g) with the weights wv */
static void dtab_column(const pde_tri *t, int kk, int r, const pde_real wv[4], pde_real *out)
{
    for (int d = 0; d < TRI_DN; d++) {
        out[d] = PDE_R(0);
    }
    for (int b = 0; b < 4; b++) {
        const pde_real *q = t->dtab + ((size_t)(r + b) * (size_t)t->dnx + (size_t)kk) * TRI_DN;
        for (int d = 0; d < TRI_DN; d++) {
            out[d] += wv[b] * q[d];
        }
    }
}

/* a cell's coefficients at its left node column (cl) and their change to the right one
 * (dc), in row j */
static void dtab_cell(const pde_tri *t, int c, int j, pde_real *cl, pde_real *dc)
{
    const int g = t->dstep, r = j / g;
    pde_real wv[4], cr[TRI_DN];
    cubic_weights((pde_real)(j - r * g) * (PDE_R(1) / (pde_real)g), wv);
    dtab_column(t, c, r, wv, cl);
    dtab_column(t, c + 1, r, wv, cr);
    for (int d = 0; d < TRI_DN; d++) {
        dc[d] = cr[d] - cl[d];
    }
}

/* the ray of camera pixel (i, j): the ray table's inside the image, else exact */
static bool pixel_ray(const pde_tri *t, int i, int j, pde_real *xn, pde_real *yn)
{
    if (i >= 0 && i < t->width && j >= 0 && j < t->height) {
        const size_t n = (size_t)t->width * (size_t)t->height, k = (size_t)j * (size_t)t->width + (size_t)i;
        *xn = t->rays[k];
        *yn = t->rays[n + k];
        return pde_isfinite(*xn);
    }
    return undistort_exact(&t->cam, (pde_real)i, (pde_real)j, xn, yn) == 0;
}
#endif

static void build_dtab(pde_tri *t, void *mem)
{
#if TRI_DTAB
    if (t->pinhole) {
        return;
    }
    const int g = dtab_step(&t->cam), W = t->width, H = t->height;
    const int gx = TRI_DWIDE * g, cx = node_cells(W, gx), cy = node_cells(H, g);
    t->dstep = g;
    t->dnx = cx + 1;
    t->dny = cy + 3;
    t->dtab = (pde_real *)mem;
    t->dcell = (uint8_t *)mem + pde_align_up((size_t)t->dnx * (size_t)t->dny * TRI_DN * sizeof(pde_real));
    const pde_lens *p = &t->proj;
    const pde_real x0 = (PDE_R(-0.5) - p->cx) / p->fx, x1 = ((pde_real)p->width - PDE_R(0.5) - p->cx) / p->fx;
    t->dxm = PDE_R(0.5) * (x0 + x1);
    t->dixh = PDE_R(2) / (x1 - x0);
    const dist_consts dc = dist_consts_of(t);
    pde_real cosk[TRI_DN][TRI_DN];
    for (int j = 0; j < TRI_DN; j++) {
        for (int i = 0; i < TRI_DN; i++) {
            cosk[j][i] = pde_cos(PDE_PI * (pde_real)j * ((pde_real)i + PDE_R(0.5)) / (pde_real)TRI_DN);
        }
    }
    /* node (k, l) at camera pixel (k gx, (l - 1) g) */
    for (int l = 0; l < t->dny; l++) {
        for (int k = 0; k < t->dnx; k++) {
            pde_real xn, yn;
            if (!pixel_ray(t, k * gx, (l - 1) * g, &xn, &yn)) {
                xn = yn = pde_nan();
            }
            dtab_node(t, &dc, xn, yn, cosk, t->dtab + ((size_t)l * (size_t)t->dnx + (size_t)k) * TRI_DN);
        }
    }
    /* the lowest degree whose cut Chebyshev terms stay below a part of the bound at every
     * node (they bound the cut's error; the cells' check below then holds the whole
     * bound): a half in float, an eighth in double, where the interpolation across the
     * camera's pixels is the larger part of the bound */
    const size_t nodes = (size_t)t->dnx * (size_t)t->dny;
    int deg = 2;
    for (size_t q = 0; q < nodes; q++) {
        const pde_real *ch = t->dtab + q * TRI_DN;
        pde_real tail = PDE_R(0);
        int d = TRI_DDEG;
        while (d > deg && pde_isfinite(ch[d]) && (tail + pde_fabs(ch[d])) * p->fx <= TRI_DTAB_CUT * TRI_DTAB_TOL_PX) {
            tail += pde_fabs(ch[d]);
            d--;
        }
        deg = d > deg ? d : deg;
    }
    t->ddeg = deg;
    for (size_t q = 0; q < nodes; q++) {
        dtab_monomials(t->dtab + q * TRI_DN, deg);
    }
    /* each cell at its centre against the exact root on the exact ray there, at the
     * TRI_DN + 1 columns where the interpolation's error peaks (between its points, and
     * the two edges) */
    pde_real chk[TRI_DN + 1];
    for (int e = 0; e <= TRI_DN; e++) {
        chk[e] = pde_cos(PDE_PI * (pde_real)e / (pde_real)TRI_DN);
    }
    for (int r = 0; r < cy; r++) {
        const int j = r * g + g / 2;
        for (int c = 0; c < cx; c++) {
            const int i = c * gx + gx / 2;
            pde_real cl[TRI_DN], dcf[TRI_DN], xn, yn, m, q, pa;
            dtab_cell(t, c, j, cl, dcf);
            const pde_real w = (pde_real)(i - c * gx) * (PDE_R(1) / (pde_real)gx);
            bool ok = pixel_ray(t, i, j, &xn, &yn) && ray_line(&dc, xn, yn, &m, &q);
            for (int e = 0; e <= TRI_DN && ok; e++) {
                const pde_real s = chk[e];
                const pde_real xd = t->dxm + s / t->dixh;
                const pde_real d = line_root(p, m, q, xd, &pa);
                pde_real v = cl[TRI_DDEG] + w * dcf[TRI_DDEG];
                for (int o = TRI_DDEG - 1; o >= 0; o--) {
                    v = v * s + (cl[o] + w * dcf[o]);
                }
                ok = d > PDE_R(0) && pde_fabs(xd + v - pa) * p->fx * d <= TRI_DTAB_TOL_PX;
            }
            t->dcell[(size_t)r * (size_t)cx + (size_t)c] = ok ? 1u : 0u;
        }
    }
    fail_neighbours(t->dcell, cx, cy);
    for (int r = 0; r < cy; r++) {
        for (int c = 0; c < cx; c++) {
            if (!t->dcell[(size_t)r * (size_t)cx + (size_t)c]) {
                const int iw = c * gx + gx < W ? gx : W - c * gx, jh = r * g + g < H ? g : H - r * g;
                t->depth_fallback_px += (size_t)iw * (size_t)jh;
            }
        }
    }
#else
    (void)t;
    (void)mem;
#endif
}

#if TRI_SIMD
/* TRI_VL pixels of a cell that holds its bound: the coefficients cl + w dc (w: the
 * lanes' positions in the cell), pa = xd + p(s) and dpa/du, then the pinhole's depth
 * with pa for the column's a. *redo: lanes with a column and a ray that missed a check
 * (a column outside the projector, the point behind either lens). */
static inline __attribute__((always_inline)) tri_m dtab_lanes(const pde_tri *t, const dist_consts *c,
                                                              const tri_v *cl, const tri_v *dc,
                                                              tri_v w, tri_v xn, tri_v yn, tri_v uu,
                                                              tri_v vnan, tri_v *zz, tri_v *g,
                                                              tri_m *redo, const int deg)
{
    const pde_real *R = c->R, *T = c->T;
    const tri_v a0 = R[0] * xn + R[1] * yn + R[2];
    const tri_v a2 = R[6] * xn + R[7] * yn + R[8];
    const tri_v xd = (uu - c->cx) * c->ifx;
    const tri_v s = (xd - t->dxm) * t->dixh;
    tri_v p = cl[deg] + w * dc[deg], dp = {0};
#pragma GCC unroll 16
    for (int d = deg - 1; d >= 0; d--) {
        dp = dp * s + p;
        p = p * s + (cl[d] + w * dc[d]);
    }
    const tri_v pa = xd + p;
    const tri_v den = a0 - pa * a2;
    const tri_v inv = PDE_R(1) / den;
    const tri_v z = (pa * T[2] - T[0]) * inv;
    *g = (T[2] * a0 - T[0] * a2) * inv * inv * (c->ifx * (PDE_R(1) + dp * t->dixh));
    const tri_v as = (tri_v)((tri_m)s & ~(tri_m)((tri_v){0} - (pde_real)-0.0));
    const tri_m have = (uu == uu) & (xn == xn);
    const tri_m ok = (as <= PDE_R(1)) & (z > PDE_R(0)) & (z * a2 + T[2] > PDE_R(0)) &
                     (den * den > PDE_R(1e-18));
    *redo = have & ~ok;
    *zz = (tri_v)(((tri_m)z & ok) | ((tri_m)vnan & ~ok));
    return ok;
}

/* pin_fx for a distorting projector with its depth table: row by row, cell by cell (a
 * pixel's arithmetic depends on its position alone, so any band gives the whole grid's
 * bits); a cell that missed its bound takes dist_lanes, a lane handed back solve(). */
static inline __attribute__((always_inline)) size_t dtab_fx_deg(const pde_tri *t, size_t i_begin, size_t n,
                                                                 const int32_t *xq, const uint16_t *mq,
                                                                 pde_real k, pde_real floor_px, pde_real *Z,
                                                                 pde_real *X, pde_real *Y, pde_real *S,
                                                                 const int deg)
{
    const size_t W = (size_t)t->width, np = W * (size_t)t->height;
    const pde_real *rx = t->rays, *ry = t->rays + np;
    const dist_consts dc = dist_consts_of(t);
    const bool use_m = mq != NULL && k > PDE_R(0);
    const tri_v vnan = pde_nan() - (tri_v){0};
    const int g = t->dstep, gx = TRI_DWIDE * g, cx = t->dnx - 1;
    const pde_real ig = PDE_R(1) / (pde_real)g, igx = PDE_R(1) / (pde_real)gx;
    tri_v lane;
    for (int l = 0; l < TRI_VL; l++) {
        lane[l] = (pde_real)l;
    }
    tri_m nvalid = {0};
    for (size_t row = i_begin - i_begin % W; row < n; row += W) {
        const int j = (int)(row / W);
        const int lo = (int)((i_begin > row ? i_begin : row) - row);
        const int hi = n - row < W ? (int)(n - row) : (int)W;
        const int r = j / g;
        pde_real wv[4], left[TRI_DN], right[TRI_DN];
        tri_v vcl[TRI_DN], vdc[TRI_DN];
        cubic_weights((pde_real)(j - r * g) * ig, wv);
        dtab_column(t, lo / gx, r, wv, left);
        for (int c = lo / gx; c < cx && c * gx < hi; c++) {
            const bool tab = t->dcell[(size_t)r * (size_t)cx + (size_t)c] != 0u;
            dtab_column(t, c + 1, r, wv, right);
            for (int d = 0; d < TRI_DN; d++) {
                vcl[d] = left[d] - (tri_v){0};
                vdc[d] = (right[d] - left[d]) - (tri_v){0};
                left[d] = right[d];
            }
            const int a = c * gx > lo ? c * gx : lo, b = c * gx + gx < hi ? c * gx + gx : hi;
            /* whole vectors, then the row's last lanes (constant lane counts and table
             * choice in each loop) */
#define DTAB_VEC(TAB, NL)                                                                          \
    do {                                                                                           \
        const size_t at = row + (size_t)i;                                                         \
        tri_v xn, yn, uu, s, zz, gg;                                                               \
        tri_m ok, redo;                                                                            \
        ray_lanes(rx + at, ry + at, (NL), vnan, &xn, &yn);                                         \
        fx_lanes_in(xq, mq, at, (NL), use_m, k, floor_px, vnan, &uu, &s);                          \
        if (TAB) {                                                                                 \
            const tri_v w = ((pde_real)(i - c * gx) + lane) * igx;                                 \
            ok = dtab_lanes(t, &dc, vcl, vdc, w, xn, yn, uu, vnan, &zz, &gg, &redo, deg);          \
        } else {                                                                                   \
            ok = dist_lanes(&dc, xn, yn, uu, vnan, &zz, &gg, &redo);                               \
        }                                                                                          \
        redo_lanes(t, xn, yn, uu, redo, &zz, &gg, &ok);                                            \
        fx_lanes_out(at, (NL), zz, gg, ok, xn, yn, s, vnan, Z, X, Y, S);                           \
        nvalid -= ok;                                                                              \
    } while (0)
            int i = a;
            if (tab) {
                for (; i + TRI_VL <= b; i += TRI_VL) {
                    DTAB_VEC(true, TRI_VL);
                }
            } else {
                for (; i + TRI_VL <= b; i += TRI_VL) {
                    DTAB_VEC(false, TRI_VL);
                }
            }
            if (i < b) {
                DTAB_VEC(tab, b - i);
            }
#undef DTAB_VEC
        }
    }
    size_t valid = 0;
    for (int l = 0; l < TRI_VL; l++) {
        valid += (size_t)nvalid[l];
    }
    return valid;
}

/* dtab_fx_deg with the calibration's degree a constant (the Horner steps unrolled) */
static size_t dtab_fx(const pde_tri *t, size_t i_begin, size_t n, const int32_t *xq, const uint16_t *mq,
                      pde_real k, pde_real floor_px, pde_real *Z, pde_real *X, pde_real *Y, pde_real *S)
{
    switch (t->ddeg) {
    case 2:
        return dtab_fx_deg(t, i_begin, n, xq, mq, k, floor_px, Z, X, Y, S, 2);
    case 3:
        return dtab_fx_deg(t, i_begin, n, xq, mq, k, floor_px, Z, X, Y, S, 3);
    case 4:
        return dtab_fx_deg(t, i_begin, n, xq, mq, k, floor_px, Z, X, Y, S, 4);
    case 5:
        return dtab_fx_deg(t, i_begin, n, xq, mq, k, floor_px, Z, X, Y, S, 5);
    case 6:
        return dtab_fx_deg(t, i_begin, n, xq, mq, k, floor_px, Z, X, Y, S, 6);
    default:
        return dtab_fx_deg(t, i_begin, n, xq, mq, k, floor_px, Z, X, Y, S, TRI_DDEG);
    }
}
#endif

/* The grid's pixels i_begin..n-1, from either decoder's x (xq or xr) and modulation (mq
 * or mr), block by block through small buffers that are copied to the outputs the
 * caller asked for. Every pixel's arithmetic is its own: any range gives the same bits
 * as the whole grid (the lanes and the scalar tail compute alike). */
static size_t points(const pde_tri *t, size_t i_begin, size_t n, const int32_t *xq,
                     const pde_real *xr, const uint16_t *mq, const pde_real *mr, pde_real k,
                     pde_real floor_px, pde_real *X, pde_real *Y, pde_real *Z, pde_real *S)
{
    pde_real zb[TRI_BLK], xb[TRI_BLK], yb[TRI_BLK], sb[TRI_BLK], ub[TRI_BLK], sub[TRI_BLK];
    size_t valid = 0;
#if TRI_SIMD
    if (xq != NULL) {
        return pin_fx(t, i_begin, n, xq, mq, k, floor_px, Z, X, Y, S);
    }
#endif
    for (size_t i0 = i_begin; i0 < n; i0 += TRI_BLK) {
        int m = n - i0 < TRI_BLK ? (int)(n - i0) : TRI_BLK;
        if (!t->pinhole) {
            valid += general_block(t, i0, m, xq, xr, mq, mr, k, floor_px, zb, xb, yb, sb);
        } else {
            block_inputs(i0, m, xq, xr, mq, mr, k, floor_px, ub, sub);
            valid += pin_block(t, i0, m, ub, sub, zb, xb, yb, sb);
        }
        const size_t bytes = (size_t)m * sizeof(pde_real);
        pde_memcpy(Z + i0, zb, bytes);
        if (X != NULL) {
            pde_memcpy(X + i0, xb, bytes);
        }
        if (Y != NULL) {
            pde_memcpy(Y + i0, yb, bytes);
        }
        if (S != NULL) {
            pde_memcpy(S + i0, sb, bytes);
        }
    }
    return valid;
}

int pde_tri_points_fx(const pde_tri *t, const int32_t *x_q16, const uint16_t *modulation,
                      pde_real k, pde_real floor_px, pde_real *X, pde_real *Y, pde_real *Z,
                      pde_real *sigma_z, size_t *valid)
{
    if (t == NULL || x_q16 == NULL || Z == NULL) {
        return PDE_EINVAL;
    }
    size_t v = points(t, 0, (size_t)t->width * (size_t)t->height, x_q16, NULL, modulation, NULL, k,
                      floor_px, X, Y, Z, sigma_z);
    if (valid != NULL) {
        *valid = v;
    }
    return 0;
}

int pde_tri_points(const pde_tri *t, const pde_real *x, const pde_real *modulation, pde_real k,
                   pde_real floor_px, pde_real *X, pde_real *Y, pde_real *Z, pde_real *sigma_z,
                   size_t *valid)
{
    if (t == NULL || x == NULL || Z == NULL) {
        return PDE_EINVAL;
    }
    size_t v = points(t, 0, (size_t)t->width * (size_t)t->height, NULL, x, NULL, modulation, k,
                      floor_px, X, Y, Z, sigma_z);
    if (valid != NULL) {
        *valid = v;
    }
    return 0;
}

int pde_tri_points_fx_levels(const pde_tri *t, const int32_t *x_q16, const uint16_t *modulation,
                             const uint8_t *level, pde_real k, pde_real floor_px, pde_real *X,
                             pde_real *Y, pde_real *Z, pde_real *sigma_z, size_t *valid)
{
    if (t == NULL) {
        return PDE_EINVAL;
    }
    return pde_tri_points_fx_rows(t, 0, t->height, x_q16, modulation, level, k, floor_px, X, Y, Z,
                                  sigma_z, valid);
}

int pde_tri_points_fx_rows(const pde_tri *t, int y0, int y1, const int32_t *x_q16,
                           const uint16_t *modulation, const uint8_t *level, pde_real k,
                           pde_real floor_px, pde_real *X, pde_real *Y, pde_real *Z,
                           pde_real *sigma_z, size_t *valid)
{
    if (t == NULL || x_q16 == NULL || Z == NULL || y0 < 0 || y1 < y0 || y1 > t->height) {
        return PDE_EINVAL;
    }
    const size_t i_begin = (size_t)y0 * (size_t)t->width, i_end = (size_t)y1 * (size_t)t->width;
    if (level != NULL) {
        for (size_t i = i_begin; i < i_end; i++) {
            if (level[i] > 15u) {
                return PDE_EINVAL;
            }
        }
    }
    size_t v = points(t, i_begin, i_end, x_q16, NULL, modulation, NULL, k, floor_px, X, Y, Z, sigma_z);
    if (valid != NULL) {
        *valid = v;
    }
    if (level == NULL || sigma_z == NULL) {
        return 0;
    }
    /* sigma_z = |dZ/du| sigma_u: the level's sigma_u in place of the model's */
    const pde_real r12 = PDE_R(1) / pde_sqrt(PDE_R(12));
    for (size_t i = i_begin; i < i_end; i++) {
        if (level[i] == 0u || !pde_isfinite(sigma_z[i])) {
            continue;
        }
        pde_real m = modulation != NULL ? (pde_real)modulation[i] : PDE_R(0);
        pde_real su = modulation != NULL && k > PDE_R(0) ? floor_px + k / m : floor_px;
        pde_real sl = (pde_real)(1L << level[i]) * r12;
        sigma_z[i] = su > PDE_R(0) ? sigma_z[i] / su * sl : sigma_z[i];
    }
    return 0;
}
