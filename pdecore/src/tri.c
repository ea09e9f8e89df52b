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

int pde_tri_workspace_size(const pde_rig *rig, size_t *bytes)
{
    if (bytes == NULL) {
        return PDE_EINVAL;
    }
    int err = pde_rig_check(rig);
    if (err) {
        return err;
    }
    *bytes = ray_bytes(rig) + col_bytes(rig);
    return 0;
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

int pde_tri_init(pde_tri *t, const pde_rig *rig, void *work, size_t work_size)
{
    size_t need;
    if (t == NULL) {
        return PDE_EINVAL;
    }
    int err = pde_tri_workspace_size(rig, &need);
    if (err) {
        return err;
    }
    if (work == NULL || work_size < need) {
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
    pde_real *rx = t->rays, *ry = t->rays + n;
    const pde_real nan = pde_nan();
    for (int j = 0; j < t->height; j++) {
        for (int i = 0; i < t->width; i++) {
            size_t k = (size_t)j * (size_t)t->width + (size_t)i;
            pde_real x, y;
            if (pde_lens_undistort(&rig->camera, (pde_real)i, (pde_real)j, &x, &y) == 0) {
                rx[k] = x;
                ry[k] = y;
            } else {
                rx[k] = ry[k] = nan;
            }
        }
    }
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
    t->cols = (pde_real *)(void *)((uint8_t *)work + ray_bytes(rig));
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
static size_t pin_fx(const pde_tri *t, size_t n, const int32_t *restrict xq,
                     const uint16_t *restrict mq, pde_real k, pde_real floor_px, pde_real *restrict Z,
                     pde_real *restrict X, pde_real *restrict Y, pde_real *restrict S)
{
    const size_t np = (size_t)t->width * (size_t)t->height;
    const pde_real *restrict rx = t->rays, *restrict ry = t->rays + np;
    const pin_consts c = pin_consts_of(t);
    const pde_real q16 = PDE_R(1) / PDE_R(65536);
    const bool use_m = mq != NULL && k > PDE_R(0);
    const tri_v vnan = pde_nan() - (tri_v){0};
    size_t i = 0;
    tri_m nvalid = {0};
    for (; i + TRI_VL <= n; i += TRI_VL) {
        tri_iv xi;
        tri_v xn, yn, s;
        __builtin_memcpy(&xi, xq + i, sizeof xi);
        __builtin_memcpy(&xn, rx + i, sizeof xn);
        __builtin_memcpy(&yn, ry + i, sizeof yn);
        if (use_m) {
            tri_hv mh;
            __builtin_memcpy(&mh, mq + i, sizeof mh);
            s = floor_px + k / __builtin_convertvector(mh, tri_v);
        } else {
            s = floor_px - (tri_v){0};
        }
        /* NaN where invalid, as block_inputs: INT32_MIN * 2^-16 = -32768 px, where a
         * valid x is >= -1/2 */
        tri_v uu = __builtin_convertvector(xi, tri_v) * q16;
        const tri_m have = uu != PDE_R(-32768);
        uu = (tri_v)(((tri_m)uu & have) | ((tri_m)vnan & ~have));
        tri_v g, zz;
        tri_m ok = pin_lanes(&c, xn, yn, uu, vnan, &zz, &g);
        __builtin_memcpy(Z + i, &zz, sizeof zz);
        if (X != NULL) {
            tri_v xx = zz * xn;
            __builtin_memcpy(X + i, &xx, sizeof xx);
        }
        if (Y != NULL) {
            tri_v yy = zz * yn;
            __builtin_memcpy(Y + i, &yy, sizeof yy);
        }
        if (S != NULL) {
            tri_m gm = (tri_m)g & ~(tri_m)((tri_v){0} - (pde_real)-0.0); /* |g| */
            tri_v sg = (tri_v)gm * s;
            tri_v ss = (tri_v)(((tri_m)sg & ok) | ((tri_m)vnan & ~ok));
            __builtin_memcpy(S + i, &ss, sizeof ss);
        }
        nvalid -= ok;
    }
    size_t valid = 0;
    for (int l = 0; l < TRI_VL; l++) {
        valid += (size_t)nvalid[l];
    }
    if (i < n) {
        pde_real ub[TRI_VL], sub[TRI_VL], zb[TRI_VL], xb[TRI_VL], yb[TRI_VL], sb[TRI_VL];
        const int m = (int)(n - i);
        block_inputs(i, m, xq, NULL, mq, NULL, k, floor_px, ub, sub);
        valid += pin_block(t, i, m, ub, sub, zb, xb, yb, sb);
        for (int l = 0; l < m; l++) {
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
    return valid;
}
#endif

/* A distorting projector's pixels, TRI_LANES at a time in lockstep: solve() is one long
 * chain of dependent divisions, so independent pixels are interleaved stage by stage
 * (the table's guess, one Newton step); a pixel whose residual was not yet small
 * enough for that one step, or that failed a check, goes through solve() itself. */
#define TRI_LANES 8

static int solve_lanes(const pde_tri *t, int n, const pde_real *xn, const pde_real *yn,
                       const pde_real *u, pde_real *z, pde_real *g, bool *ok)
{
    const pde_real *R = t->R, *T = t->t;
    const pde_real fx = t->proj.fx, cx = t->proj.cx;
    pde_real a0[TRI_LANES], a1[TRI_LANES], a2[TRI_LANES], zz[TRI_LANES];
    bool good[TRI_LANES];
    for (int l = 0; l < n; l++) {
        a0[l] = R[0] * xn[l] + R[1] * yn[l] + R[2];
        a1[l] = R[3] * xn[l] + R[4] * yn[l] + R[5];
        a2[l] = R[6] * xn[l] + R[7] * yn[l] + R[8];
        pde_real a = (u[l] - cx) * t->ifx;
        zz[l] = (a * T[2] - T[0]) / (a0[l] - a * a2[l]);
    }
    for (int s = 0; s < 2; s++) {
        for (int l = 0; l < n; l++) {
            pde_real w = zz[l] * a2[l] + T[2];
            pde_real a = column_a(t, u[l], (zz[l] * a1[l] + T[1]) / w);
            zz[l] = (a * T[2] - T[0]) / (a0[l] - a * a2[l]);
        }
    }
    int redo = 0;
    for (int l = 0; l < n; l++) {
        pde_real w = zz[l] * a2[l] + T[2];
        pde_real iw = PDE_R(1) / w;
        pde_real pa = (zz[l] * a0[l] + T[0]) * iw, pb = (zz[l] * a1[l] + T[1]) * iw;
        pde_real xd, yd, J[4];
        pde_lens_distort_jac(&t->proj, pa, pb, &xd, &yd, J);
        pde_real f = fx * xd + cx - u[l];
        pde_real fp = fx * (J[0] * (a0[l] * T[2] - a2[l] * T[0]) + J[1] * (a1[l] * T[2] - a2[l] * T[1])) *
                      iw * iw;
        pde_real zn = zz[l] - f / fp;
        good[l] = pde_fabs(f) <= t->quad_px && w > PDE_R(0) && zn > PDE_R(0) &&
                  zn * a2[l] + T[2] > PDE_R(0) && pde_fabs(fp) > PDE_R(0);
        z[l] = zn;
        g[l] = PDE_R(1) / fp;
    }
    for (int l = 0; l < n; l++) {
        ok[l] = good[l] || solve(t, xn[l], yn[l], u[l], &z[l], &g[l]);
        redo += !good[l];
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
        solve_lanes(t, nl, xn, yn, uu, z, g, ok);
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

/* The grid, from either decoder's x (xq or xr) and modulation (mq or mr), block by
 * block through small buffers that are copied to the outputs the caller asked for. */
static size_t points(const pde_tri *t, const int32_t *xq, const pde_real *xr, const uint16_t *mq,
                     const pde_real *mr, pde_real k, pde_real floor_px, pde_real *X, pde_real *Y,
                     pde_real *Z, pde_real *S)
{
    const size_t n = (size_t)t->width * (size_t)t->height;
    pde_real zb[TRI_BLK], xb[TRI_BLK], yb[TRI_BLK], sb[TRI_BLK], ub[TRI_BLK], sub[TRI_BLK];
    size_t valid = 0;
#if TRI_SIMD
    if (t->pinhole && xq != NULL) {
        return pin_fx(t, n, xq, mq, k, floor_px, Z, X, Y, S);
    }
#endif
    for (size_t i0 = 0; i0 < n; i0 += TRI_BLK) {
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
    size_t v = points(t, x_q16, NULL, modulation, NULL, k, floor_px, X, Y, Z, sigma_z);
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
    size_t v = points(t, NULL, x, NULL, modulation, k, floor_px, X, Y, Z, sigma_z);
    if (valid != NULL) {
        *valid = v;
    }
    return 0;
}

int pde_tri_points_fx_levels(const pde_tri *t, const int32_t *x_q16, const uint16_t *modulation,
                             const uint8_t *level, pde_real k, pde_real floor_px, pde_real *X,
                             pde_real *Y, pde_real *Z, pde_real *sigma_z, size_t *valid)
{
    if (t == NULL || x_q16 == NULL || Z == NULL) {
        return PDE_EINVAL;
    }
    if (level != NULL) {
        for (size_t i = 0; i < (size_t)t->width * (size_t)t->height; i++) {
            if (level[i] > 15u) {
                return PDE_EINVAL;
            }
        }
    }
    size_t v = points(t, x_q16, NULL, modulation, NULL, k, floor_px, X, Y, Z, sigma_z);
    if (valid != NULL) {
        *valid = v;
    }
    if (level == NULL || sigma_z == NULL) {
        return 0;
    }
    /* sigma_z = |dZ/du| sigma_u: the level's sigma_u in place of the model's */
    const pde_real r12 = PDE_R(1) / pde_sqrt(PDE_R(12));
    for (size_t i = 0; i < (size_t)t->width * (size_t)t->height; i++) {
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
