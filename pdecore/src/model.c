/*
 * The PDE model of a measured wound (pdecore/model.h): frame and centre from the margin
 * and the bed, the margin resampled on rays from the centre, the interior curves fitted
 * by least squares through pde_bw_cardinal, the mode count chosen by the axial RMS, a
 * lid patch on the same margin, and the area, volume and mass of the pair.
 */
#include "pdecore/model.h"
#include "pdecore/linalg.h"
#include "pdecore/pdmath.h"

#define MAXN PDE_BW_MAX_N
#define TN PDE_MODEL_TABLE_NODES
#define NCOL(N) (3 + 4 * (N)) /* fit unknowns per coordinate */
#define NMC(N) (1 + 2 * (N))  /* margin Fourier terms */
#define MAXCOL NCOL(MAXN)
#define MAXMC NMC(MAXN)
#define RMS_RAYS 128          /* margin samples of the RMS check's initial guess */
#define RMS_RADII 33          /* radial-profile samples of the same */
#define OUTSIDE_FRACTION PDE_R(1.02) /* beyond this radius fraction a sample is outside */

/* ---- small vector helpers ------------------------------------------------------------ */

static pde_real dot3(const pde_real a[3], const pde_real b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross3(const pde_real a[3], const pde_real b[3], pde_real c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

static pde_real norm3(const pde_real a[3])
{
    return pde_sqrt(dot3(a, a));
}

/* ---- workspace carving ----------------------------------------------------------------- */

typedef struct carve {
    unsigned char *base; /* NULL: only count */
    size_t off;
} carve;

static void *take(carve *c, size_t bytes)
{
    const size_t at = pde_align_up(c->off);
    c->off = at + pde_align_up(bytes);
    return c->base != NULL ? (void *)(c->base + at) : NULL;
}

static pde_real *take_r(carve *c, size_t n)
{
    return (pde_real *)take(c, n * sizeof(pde_real));
}

/* ---- frames ---------------------------------------------------------------------------- */

/* Local coordinates (xi, eta, h) = e_i . (p - o). */
typedef struct frame {
    pde_real o[3];
    pde_real e[3][3]; /* e1, e2, e3 */
} frame;

static void to_local(const frame *f, const pde_real p[3], pde_real q[3])
{
    const pde_real d[3] = {p[0] - f->o[0], p[1] - f->o[1], p[2] - f->o[2]};
    for (int i = 0; i < 3; i++) {
        q[i] = dot3(f->e[i], d);
    }
}

static void vec_to_cam(const frame *f, const pde_real q[3], pde_real p[3])
{
    for (int c = 0; c < 3; c++) {
        p[c] = q[0] * f->e[0][c] + q[1] * f->e[1][c] + q[2] * f->e[2][c];
    }
}

static void vec_to_local(const frame *f, const pde_real p[3], pde_real q[3])
{
    for (int i = 0; i < 3; i++) {
        q[i] = dot3(f->e[i], p);
    }
}

/* e1, e2 from e3: the camera's x axis (or y) projected on the plane normal to e3. */
static void complete_frame(frame *f)
{
    const pde_real *e3 = f->e[2];
    pde_real ax[3] = {PDE_R(1), PDE_R(0), PDE_R(0)};
    if (pde_fabs(e3[0]) > PDE_R(0.9)) {
        ax[0] = PDE_R(0);
        ax[1] = PDE_R(1);
    }
    const pde_real d = dot3(ax, e3);
    pde_real e1[3] = {ax[0] - d * e3[0], ax[1] - d * e3[1], ax[2] - d * e3[2]};
    const pde_real n = norm3(e1);
    for (int c = 0; c < 3; c++) {
        f->e[0][c] = e1[c] / n;
    }
    cross3(f->e[2], f->e[0], f->e[1]);
}

/* ---- sample sets ----------------------------------------------------------------------- */

static int cloud_check(const pde_model_cloud *c)
{
    if (c == NULL || c->x == NULL || c->y == NULL || c->z == NULL) {
        return PDE_EINVAL;
    }
    if (c->width < 1 || c->height < 1 || c->width > (1 << 24) || c->height > (1 << 24) ||
        (long long)c->width * c->height > (1LL << 28) || c->row_stride < 0 ||
        c->pixel_stride < 0) {
        return PDE_EINVAL;
    }
    if ((c->mask != NULL && c->mask_stride < c->width) ||
        (c->sigma != NULL && c->sigma_stride < c->width)) {
        return PDE_EINVAL;
    }
    return 0;
}

/* Walks the valid samples of a set in storage order. */
typedef struct cursor {
    const pde_model_cloud *c;
    int i, j;
    uint8_t mmin;
} cursor;

static void cursor_init(cursor *cu, const pde_model_cloud *c)
{
    cu->c = c;
    cu->i = 0;
    cu->j = 0;
    cu->mmin = c->mask_min > 0 ? c->mask_min : (uint8_t)1;
}

/* The next valid sample: 1 with its point and weight, 0 at the end, PDE_EDOM or
 * PDE_EINVAL for a bad sigma. */
static int cursor_next(cursor *cu, pde_real p[3], pde_real *w)
{
    const pde_model_cloud *c = cu->c;
    const size_t ps = (size_t)c->pixel_stride;
    for (; cu->j < c->height; cu->j++, cu->i = 0) {
        const size_t j = (size_t)cu->j;
        const uint8_t *mrow = c->mask != NULL ? c->mask + j * (size_t)c->mask_stride : NULL;
        const pde_real *xr = c->x + j * (size_t)c->row_stride;
        const pde_real *yr = c->y + j * (size_t)c->row_stride;
        const pde_real *zr = c->z + j * (size_t)c->row_stride;
        for (int i = cu->i; i < c->width; i++) {
            if (mrow != NULL && mrow[i] < cu->mmin) {
                continue;
            }
            const size_t o = (size_t)i * ps;
            p[0] = xr[o];
            p[1] = yr[o];
            p[2] = zr[o];
            if (!pde_isfinite(p[0]) || !pde_isfinite(p[1]) || !pde_isfinite(p[2])) {
                continue;
            }
            cu->i = i + 1;
            *w = PDE_R(1);
            if (c->sigma != NULL) {
                const pde_real s = c->sigma[j * (size_t)c->sigma_stride + (size_t)i];
                if (!pde_isfinite(s)) {
                    return PDE_EDOM;
                }
                if (!(s > PDE_R(0))) {
                    return PDE_EINVAL;
                }
                *w = PDE_R(1) / (s * s);
            }
            return 1;
        }
    }
    return 0;
}

/* Picks P of n valid samples evenly spread in storage order: the k-th is picked when
 * floor(((k + 1) P + phase) / n) > floor((k P + phase) / n); phase (0..n-1) shifts the
 * pick within each stride (the RMS check takes n / 2: other samples than the fit's).
 * Kept as the remainder of k P + phase modulo n, so a step costs no division. */
typedef struct picker {
    long long n, P, r;
} picker;

static void picker_init(picker *pk, long long n, long long P, long long phase)
{
    pk->n = n;
    pk->P = P;
    pk->r = n > 0 ? phase % n : 0;
}

static bool picker_next(picker *pk)
{
    if (pk->P >= pk->n) {
        return true;
    }
    pk->r += pk->P;
    if (pk->r >= pk->n) {
        pk->r -= pk->n;
        return true;
    }
    return false;
}

/* ---- Hermite tables in u --------------------------------------------------------------- */

typedef struct hermite {
    int i;                  /* interval [u_i, u_i+1] */
    pde_real w[4];          /* value weights of f_i, h f'_i, f_i+1, h f'_i+1 */
    pde_real d[4];          /* derivative weights (d/du) */
} hermite;

static void hermite_at(pde_real u, hermite *h)
{
    const pde_real x = u * (pde_real)(TN - 1);
    int i = (int)x;
    if (i > TN - 2) {
        i = TN - 2;
    }
    if (i < 0) {
        i = 0;
    }
    const pde_real t = x - (pde_real)i, t2 = t * t, omt = PDE_R(1) - t;
    h->i = i;
    h->w[0] = (PDE_R(1) + PDE_R(2) * t) * omt * omt;
    h->w[1] = t * omt * omt;
    h->w[2] = t2 * (PDE_R(3) - PDE_R(2) * t);
    h->w[3] = t2 * (t - PDE_R(1));
    const pde_real inv_h = (pde_real)(TN - 1);
    h->d[0] = PDE_R(6) * t * (t - PDE_R(1)) * inv_h;
    h->d[1] = (PDE_R(3) * t2 - PDE_R(4) * t + PDE_R(1)) * inv_h;
    h->d[2] = -h->d[0];
    h->d[3] = (PDE_R(3) * t2 - PDE_R(2) * t) * inv_h;
}

/* Profile table of a patch in a local frame: for node i and mode n, 12 reals: A_n(u_i)
 * (3), B_n(u_i) (3), then h A_n'(u_i), h B_n'(u_i), h = 1/(TN-1). */
typedef struct profile {
    int N;
    pde_real *t;            /* TN * (N+1) * 12 */
} profile;

static size_t profile_reals(int N)
{
    return (size_t)TN * (size_t)(N + 1) * 12u;
}

static int profile_build(profile *pr, const pde_bw_patch *patch, const frame *f)
{
    const int N = patch->N;
    pr->N = N;
    const pde_real hstep = PDE_R(1) / (pde_real)(TN - 1);
    for (int n = 0; n <= N; n++) {
        pde_real cl[8][3];
        for (int r = 0; r < 8; r++) {
            pde_real v[3] = {patch->coef[n][r][0], patch->coef[n][r][1], patch->coef[n][r][2]};
            if (n == 0 && r == 0) {
                for (int c = 0; c < 3; c++) {
                    v[c] -= f->o[c];
                }
            }
            vec_to_local(f, v, cl[r]);
        }
        for (int i = 0; i < TN; i++) {
            const pde_real u = (pde_real)i * hstep;
            pde_real tab[2][4];
            int err = pde_bw_basis_derivs(patch->a, n, u, 1, tab);
            if (err) {
                return err;
            }
            const pde_real *phi = tab[0], *dphi = tab[1];
            pde_real *dst = pr->t + ((size_t)i * (size_t)(N + 1) + (size_t)n) * 12u;
            for (int c = 0; c < 3; c++) {
                pde_real A = PDE_R(0), B = PDE_R(0), dA = PDE_R(0), dB = PDE_R(0);
                for (int k = 0; k < 4; k++) {
                    A += phi[k] * cl[k][c];
                    B += phi[k] * cl[4 + k][c];
                    dA += dphi[k] * cl[k][c];
                    dB += dphi[k] * cl[4 + k][c];
                }
                dst[c] = A;
                dst[3 + c] = B;
                dst[6 + c] = dA * hstep;
                dst[9 + c] = dB * hstep;
            }
        }
    }
    return 0;
}

/* X, X_u, X_v of the tabulated patch at (u, v), local frame, for coordinates 0..nc-1
 * (2: the in-plane map only); c1, s1 = cos v, sin v. */
static void profile_eval(const profile *pr, pde_real u, pde_real c1, pde_real s1, int nc,
                         pde_real X[3], pde_real Xu[3], pde_real Xv[3])
{
    hermite h;
    hermite_at(u, &h);
    const int N = pr->N;
    const pde_real *t0 = pr->t + (size_t)h.i * (size_t)(N + 1) * 12u;
    const pde_real *t1 = t0 + (size_t)(N + 1) * 12u;
    pde_real cn = PDE_R(1), sn = PDE_R(0);
    for (int c = 0; c < 3; c++) {
        X[c] = Xu[c] = Xv[c] = PDE_R(0);
    }
    for (int n = 0; n <= N; n++) {
        const pde_real *a = t0 + 12 * n, *b = t1 + 12 * n;
        const pde_real nn = (pde_real)n;
        for (int c = 0; c < nc; c++) {
            const pde_real A = h.w[0] * a[c] + h.w[1] * a[6 + c] + h.w[2] * b[c] + h.w[3] * b[6 + c];
            const pde_real B = h.w[0] * a[3 + c] + h.w[1] * a[9 + c] + h.w[2] * b[3 + c] +
                               h.w[3] * b[9 + c];
            const pde_real dA = h.d[0] * a[c] + h.d[1] * a[6 + c] + h.d[2] * b[c] +
                                h.d[3] * b[6 + c];
            const pde_real dB = h.d[0] * a[3 + c] + h.d[1] * a[9 + c] + h.d[2] * b[3 + c] +
                                h.d[3] * b[9 + c];
            X[c] += A * cn + B * sn;
            Xu[c] += dA * cn + dB * sn;
            Xv[c] += nn * (B * cn - A * sn);
        }
        const pde_real cn1 = cn * c1 - sn * s1;
        sn = sn * c1 + cn * s1;
        cn = cn1;
    }
}

/* The height (coordinate 2) alone at (u, v), c1, s1 = cos v, sin v. */
static pde_real profile_height(const profile *pr, pde_real u, pde_real c1, pde_real s1)
{
    hermite h;
    hermite_at(u, &h);
    const int N = pr->N;
    const pde_real *t0 = pr->t + (size_t)h.i * (size_t)(N + 1) * 12u;
    const pde_real *t1 = t0 + (size_t)(N + 1) * 12u;
    pde_real cn = PDE_R(1), sn = PDE_R(0), x = PDE_R(0);
    for (int n = 0; n <= N; n++) {
        const pde_real *a = t0 + 12 * n, *b = t1 + 12 * n;
        const pde_real A = h.w[0] * a[2] + h.w[1] * a[8] + h.w[2] * b[2] + h.w[3] * b[8];
        const pde_real B = h.w[0] * a[5] + h.w[1] * a[11] + h.w[2] * b[5] + h.w[3] * b[11];
        x += A * cn + B * sn;
        const pde_real cn1 = cn * c1 - sn * s1;
        sn = sn * c1 + cn * s1;
        cn = cn1;
    }
    return x;
}

/* cos, sin of v + d from c, s = cos v, sin v (a short series when d is small). */
static void rotate(pde_real c, pde_real s, pde_real d, pde_real *cn, pde_real *sn)
{
    pde_real sd, cd;
    if (pde_fabs(d) < PDE_R(0.03)) {
        const pde_real d2 = d * d;
        sd = d * (PDE_R(1) - d2 / PDE_R(6) * (PDE_R(1) - d2 / PDE_R(20) *
                                              (PDE_R(1) - d2 / PDE_R(42))));
        cd = PDE_R(1) - d2 / PDE_R(2) * (PDE_R(1) - d2 / PDE_R(12) *
                                          (PDE_R(1) - d2 / PDE_R(30) *
                                                          (PDE_R(1) - d2 / PDE_R(56))));
    } else {
        pde_sincos(d, &sd, &cd);
    }
    *cn = c * cd - s * sd;
    *sn = s * cd + c * sd;
}

/* Newton on the in-plane map: (u, v) with X(u, v)_{xi, eta} = q, from *u, *v. Damped
 * Gauss-Newton steps, halved until the residual falls (the map can be flat in u at the
 * margin: rho'(0) = 0 for k = 1). Returns 0 converged, 1 stopped above tolerance, 2
 * outside (stopped at u = 0 above tolerance: the point lies beyond the margin). X gets
 * the point at the final (u, v), its height included. */
static int invert_plane(const profile *pr, const pde_real q[2], pde_real tol, pde_real *u,
                        pde_real *v, pde_real X[3])
{
    pde_real Xu[3], Xv[3], Xt[3], Xut[3], Xvt[3];
    pde_real uu = *u, vv = *v, cv, sv;
    pde_sincos(vv, &sv, &cv);
    profile_eval(pr, uu, cv, sv, 2, X, Xu, Xv);
    pde_real r0 = q[0] - X[0], r1 = q[1] - X[1], rn = pde_fabs(r0) + pde_fabs(r1);
    int status = 1;
    for (int it = 0; it < 24; it++) {
        if (rn <= tol) {
            status = 0;
            break;
        }
        /* (J^T J + lambda I) d = J^T r */
        const pde_real a11 = Xu[0] * Xu[0] + Xu[1] * Xu[1];
        const pde_real a22 = Xv[0] * Xv[0] + Xv[1] * Xv[1];
        const pde_real a12 = Xu[0] * Xv[0] + Xu[1] * Xv[1];
        const pde_real lam = PDE_R(1e-10) * (a11 + a22);
        const pde_real b1 = Xu[0] * r0 + Xu[1] * r1, b2 = Xv[0] * r0 + Xv[1] * r1;
        const pde_real m11 = a11 + lam, m22 = a22 + lam;
        const pde_real det = m11 * m22 - a12 * a12;
        if (!(det > PDE_R(0))) {
            break;
        }
        pde_real du = (m22 * b1 - a12 * b2) / det, dv = (m11 * b2 - a12 * b1) / det;
        du = pde_fmin(PDE_R(0.25), pde_fmax(PDE_R(-0.25), du));
        dv = pde_fmin(PDE_R(0.5), pde_fmax(PDE_R(-0.5), dv));
        bool moved = false;
        for (int half = 0; half < 8 && !moved; half++) {
            const pde_real ut = pde_fmin(PDE_R(1), pde_fmax(PDE_R(0), uu + du));
            pde_real ct, st;
            rotate(cv, sv, dv, &ct, &st);
            profile_eval(pr, ut, ct, st, 2, Xt, Xut, Xvt);
            const pde_real t0 = q[0] - Xt[0], t1 = q[1] - Xt[1];
            const pde_real tn = pde_fabs(t0) + pde_fabs(t1);
            if (tn < rn) {
                moved = true;
                uu = ut;
                vv += dv;
                cv = ct;
                sv = st;
                r0 = t0;
                r1 = t1;
                rn = tn;
                for (int c = 0; c < 2; c++) {
                    X[c] = Xt[c];
                    Xu[c] = Xut[c];
                    Xv[c] = Xvt[c];
                }
            } else {
                du *= PDE_R(0.5);
                dv *= PDE_R(0.5);
            }
        }
        if (!moved) {
            break;
        }
    }
    /* stopped near the margin with the point still beyond the surface, radially: the
     * point is outside the patch's margin (q is relative to the centre) */
    if (status != 0 && uu < PDE_R(0.1) && r0 * q[0] + r1 * q[1] > PDE_R(0)) {
        status = 2;
    }
    *u = uu;
    *v = vv;
    X[2] = profile_height(pr, uu, cv, sv);
    return status;
}

/* ---- the fit --------------------------------------------------------------------------- */

typedef struct fitctx {
    const pde_model_params *p;
    int nmax;               /* modes tabulated */
    int M;                  /* margin rays */
    frame fr;               /* origin at the centre's foot */
    pde_real scale;         /* margin perimeter / pi */
    pde_real tol;           /* Newton tolerance, mm */
    pde_real kappa;         /* radial profile in use */
    pde_real ka, kb;        /* normalised in-plane coordinates (ka xi, kb eta) */
    pde_real *R;            /* M ray radii */
    pde_real *P;            /* M x 3 margin samples, local */
    pde_real marg[MAXMC][3];/* margin Fourier terms, local: 0 mean, 2n-1 cos, 2n sin */
    pde_real *card;         /* cardinal table: TN x (nmax+1) x 4 x 2 */
    pde_real *G, *Am, *Ap;  /* normal equations */
    int ldg, ldm;           /* their leading dimensions (the last accumulate's N) */
    pde_real *X;            /* solutions, (nmax+1) x MAXCOL x 3 */
    pde_real *B, *rhs;      /* LU matrix, right-hand sides */
    void *cw;               /* pde_linalg_cond1's workspace, cw_bytes */
    size_t cw_bytes;
    int *piv;
    pde_real *prof_t;       /* profile table storage */
    pde_real *S;            /* gathered samples, fit_points x SW */
    pde_bw_plan *plan;
    pde_bw_patch *patch[2]; /* bed, lid being built */
    pde_real *curves;       /* 4 x 3 x (2 nmax + 2) samples */
    void *solve_work;
    size_t solve_bytes;
    void *rms_work;
    size_t rms_bytes;
    void *solid_work;
    size_t solid_bytes;
} fitctx;

static pde_real *sol(const fitctx *cx, int N)
{
    return cx->X + (size_t)N * MAXCOL * 3u;
}

/* u from the radius fraction f = rho(u) = 1 - (1-k) u - k u^2 */
static pde_real warp_inv(pde_real k, pde_real f)
{
    if (f >= PDE_R(1)) {
        return PDE_R(0);
    }
    if (f <= PDE_R(0)) {
        return PDE_R(1);
    }
    const pde_real g = PDE_R(1) - f, b = PDE_R(1) - k;
    return PDE_R(2) * g / (b + pde_sqrt(b * b + PDE_R(4) * k * g));
}

/* The radius fraction f = r / R(theta) of a local point and its polar angle theta in
 * [0, 2 pi), both in the normalised coordinates: 0, or 1 when outside the margin. */
static int radius_fraction(const fitctx *cx, const pde_real q[3], pde_real *f, pde_real *theta)
{
    const pde_real x = cx->ka * q[0], y = cx->kb * q[1];
    const pde_real r = pde_hypot(x, y);
    pde_real th = pde_atan2(y, x);
    if (th < PDE_R(0)) {
        th += PDE_TWO_PI;
    }
    const pde_real a = th * (pde_real)cx->M / PDE_TWO_PI;
    int j = (int)a;
    if (j >= cx->M) {
        j = cx->M - 1;
    }
    const pde_real fr = a - (pde_real)j;
    const pde_real R = cx->R[j] * (PDE_R(1) - fr) + cx->R[(j + 1) % cx->M] * fr;
    *f = r / R;
    *theta = th;
    return *f > OUTSIDE_FRACTION ? 1 : 0;
}

/* Design row at (u, v) for modes 0..N: arow (NCOL(N)) and the margin's terms mrow
 * (NMC(N)); derivatives none. */
static void design_row(const fitctx *cx, int N, pde_real u, pde_real v, pde_real *arow,
                       pde_real *mrow)
{
    hermite h;
    hermite_at(u, &h);
    const size_t stride = (size_t)(cx->nmax + 1) * 8u;
    const pde_real *t0 = cx->card + (size_t)h.i * stride, *t1 = t0 + stride;
    pde_real s1, c1;
    pde_sincos(v, &s1, &c1);
    pde_real cn = PDE_R(1), sn = PDE_R(0);
    for (int n = 0; n <= N; n++) {
        pde_real g[4];
        const pde_real *a = t0 + 8 * n, *b = t1 + 8 * n;
        for (int k = 0; k < 4; k++) {
            g[k] = h.w[0] * a[2 * k] + h.w[1] * a[2 * k + 1] + h.w[2] * b[2 * k] +
                   h.w[3] * b[2 * k + 1];
        }
        if (n == 0) {
            arow[0] = g[1];
            arow[1] = g[2];
            arow[2] = g[3];
            mrow[0] = g[0];
        } else {
            pde_real *ar = arow + 3 + 4 * (n - 1);
            ar[0] = g[1] * cn;
            ar[1] = g[2] * cn;
            ar[2] = g[1] * sn;
            ar[3] = g[2] * sn;
            mrow[2 * n - 1] = g[0] * cn;
            mrow[2 * n] = g[0] * sn;
        }
        const pde_real cn1 = cn * c1 - sn * s1;
        sn = sn * c1 + cn * s1;
        cn = cn1;
    }
}

/* Margin's contribution to coordinate c at a design row. */
static pde_real margin_part(const fitctx *cx, int N, const pde_real *mrow, int c)
{
    pde_real s = PDE_R(0);
    for (int m = 0; m < NMC(N); m++) {
        s += mrow[m] * cx->marg[m][c];
    }
    return s;
}

/* Gathered samples: SW reals each, local coordinates (origin at the centre), weight
 * (0: excluded), radius fraction f = r / R(theta), theta, and the parameters u, v. */
#define SW 8
enum { S_XI = 0, S_ETA = 1, S_H = 2, S_W = 3, S_F = 4, S_TH = 5, S_U = 6, S_V = 7 };

/* Gathers up to P valid samples of a set, evenly spread in storage order, into S (cap
 * samples): those outside the margin are left out and counted. */
static int gather(const fitctx *cx, const pde_model_cloud *cl, long long nvalid, long long P,
                  pde_real *S, long long cap, long long *count, long long *outside)
{
    cursor cu;
    cursor_init(&cu, cl);
    pde_real pt[3], w;
    long long n = 0, out = 0;
    picker pk;
    picker_init(&pk, nvalid, P, 0);
    int got;
    while ((got = cursor_next(&cu, pt, &w)) == 1) {
        if (!picker_next(&pk) || n >= cap) {
            continue;
        }
        pde_real *sp = S + n * SW;
        to_local(&cx->fr, pt, sp);
        if (radius_fraction(cx, sp, &sp[S_F], &sp[S_TH])) {
            out++;
            continue;
        }
        sp[S_W] = w;
        n++;
    }
    if (got < 0) {
        return got;
    }
    *count = n;
    if (outside != NULL) {
        *outside = out;
    }
    return 0;
}

/* The construction's parameters of every gathered sample for radial profile kappa. */
static void assign_all(const fitctx *cx, pde_real *S, long long n)
{
    for (long long i = 0; i < n; i++) {
        pde_real *sp = S + i * SW;
        sp[S_U] = warp_inv(cx->kappa, sp[S_F]);
        sp[S_V] = sp[S_TH];
    }
}

/* Accumulates the normal equations of modes 0..N over every step-th gathered sample at
 * its parameters (S_U, S_V): G (upper), and either the margin terms Am and the point
 * terms Ap (all coordinates: full), or only Ap's height column with the margin's part
 * taken off (not full). *used: samples with a weight. */
static void accumulate(fitctx *cx, const pde_real *S, long long n, int step, int N, bool full,
                       long long *used)
{
    enum { BLK = 8 }; /* rows per update: G is read and written once per block */
    const int nc = NCOL(N), nm = NMC(N);
    cx->ldg = nc;
    cx->ldm = nm;
    pde_memset(cx->G, 0, (size_t)nc * (size_t)nc * sizeof(pde_real));
    if (full) {
        pde_memset(cx->Am, 0, (size_t)nc * (size_t)nm * sizeof(pde_real));
    }
    pde_memset(cx->Ap, 0, (size_t)nc * 3u * sizeof(pde_real));
    /* the block transposed, so that every product below runs over contiguous rows */
    pde_real a[MAXCOL][BLK], wa[MAXCOL][BLK], mr[MAXMC][BLK], b[3][BLK];
    pde_real arow[MAXCOL], mrow[MAXMC];
    long long n_used = 0;
    long long s = 0;
    while (s < n) {
        int nb = 0;
        for (; nb < BLK && s < n; s += step) {
            const pde_real *sp = S + s * SW;
            const pde_real w = sp[S_W];
            if (w == PDE_R(0)) {
                continue;
            }
            design_row(cx, N, sp[S_U], sp[S_V], arow, mrow);
            for (int i = 0; i < nc; i++) {
                a[i][nb] = arow[i];
                wa[i][nb] = w * arow[i];
            }
            for (int m = 0; m < nm; m++) {
                mr[m][nb] = mrow[m];
            }
            if (full) {
                b[0][nb] = sp[S_XI];
                b[1][nb] = sp[S_ETA];
                b[2][nb] = sp[S_H];
            } else {
                b[2][nb] = sp[S_H] - margin_part(cx, N, mrow, 2);
            }
            nb++;
        }
        for (int q = nb; q < BLK; q++) { /* pad the block with zero rows */
            for (int i = 0; i < nc; i++) {
                a[i][q] = wa[i][q] = PDE_R(0);
            }
            for (int m = 0; m < nm; m++) {
                mr[m][q] = PDE_R(0);
            }
            b[0][q] = b[1][q] = b[2][q] = PDE_R(0);
        }
        for (int i = 0; i < nc; i++) {
            const pde_real *wi = wa[i];
            pde_real *gi = cx->G + (size_t)i * (size_t)nc;
            for (int j = i; j < nc; j++) {
                const pde_real *aj = a[j];
                pde_real acc = PDE_R(0);
                for (int q = 0; q < BLK; q++) {
                    acc += wi[q] * aj[q];
                }
                gi[j] += acc;
            }
            if (full) {
                pde_real *ai = cx->Am + (size_t)i * (size_t)nm;
                for (int m = 0; m < nm; m++) {
                    pde_real acc = PDE_R(0);
                    for (int q = 0; q < BLK; q++) {
                        acc += wi[q] * mr[m][q];
                    }
                    ai[m] += acc;
                }
            }
            for (int c = full ? 0 : 2; c < 3; c++) {
                pde_real acc = PDE_R(0);
                for (int q = 0; q < BLK; q++) {
                    acc += wi[q] * b[c][q];
                }
                cx->Ap[3 * i + c] += acc;
            }
        }
        n_used += nb;
    }
    *used = n_used;
}

/* Solves the leading NCOL(N) block for coordinates c0..c1 into sol(N): equilibrated,
 * LU. rhs from Ap minus the margin's terms (full) or Ap's height column as is. */
static int solve_block(fitctx *cx, int N, bool full, int c0, int c1, pde_real *cond)
{
    const int nc = NCOL(N), nm = NMC(N), ncg = cx->ldg, nmg = cx->ldm;
    if (nc > ncg || nm > nmg) {
        return PDE_EINVAL;
    }
    pde_real d[MAXCOL];
    for (int i = 0; i < nc; i++) {
        const pde_real gii = cx->G[(size_t)i * (size_t)ncg + (size_t)i];
        if (!(gii > PDE_R(0)) || !pde_isfinite(gii)) {
            return PDE_ESINGULAR;
        }
        d[i] = PDE_R(1) / pde_sqrt(gii);
    }
    for (int i = 0; i < nc; i++) {
        for (int j = 0; j < nc; j++) {
            const int a = i < j ? i : j, b = i < j ? j : i;
            cx->B[(size_t)i * (size_t)nc + (size_t)j] =
                d[i] * d[j] * cx->G[(size_t)a * (size_t)ncg + (size_t)b];
        }
        for (int c = c0; c <= c1; c++) {
            pde_real r = cx->Ap[3 * i + c];
            if (full) {
                for (int m = 0; m < nm; m++) {
                    r -= cx->Am[(size_t)i * (size_t)nmg + (size_t)m] * cx->marg[m][c];
                }
            }
            cx->rhs[3 * i + c] = d[i] * r;
        }
    }
    if (cond != NULL) {
        int err = pde_linalg_cond1(nc, cx->B, nc, cx->cw, cx->cw_bytes, cond);
        if (err) {
            return err;
        }
    }
    int err = pde_linalg_lu(nc, cx->B, nc, cx->piv);
    if (err) {
        return err;
    }
    err = pde_linalg_lu_solve(nc, cx->B, nc, cx->piv, cx->rhs, 3, 3);
    if (err) {
        return err;
    }
    pde_real *x = sol(cx, N);
    for (int i = 0; i < nc; i++) {
        for (int c = c0; c <= c1; c++) {
            x[3 * i + c] = d[i] * cx->rhs[3 * i + c];
            if (!pde_isfinite(x[3 * i + c])) {
                return PDE_ESINGULAR;
            }
        }
    }
    return 0;
}

/* Axial RMS at the samples' parameters of every solved N (every step-th sample). */
static void residuals(const fitctx *cx, const pde_real *S, long long n, int step, int nmax,
                      const bool *ok, pde_real *rms)
{
    pde_real ss[MAXN + 1];
    long long cnt = 0;
    for (int N = 0; N <= MAXN; N++) {
        ss[N] = PDE_R(0);
    }
    pde_real arow[MAXCOL], mrow[MAXMC];
    for (long long s = 0; s < n; s += step) {
        const pde_real *sp = S + s * SW;
        if (sp[S_W] == PDE_R(0)) {
            continue;
        }
        design_row(cx, nmax, sp[S_U], sp[S_V], arow, mrow);
        /* running sums by mode, so each N costs only its own columns */
        pde_real mpart = PDE_R(0);
        for (int N = 0; N <= nmax; N++) {
            if (N == 0) {
                mpart += mrow[0] * cx->marg[0][2];
            } else {
                mpart += mrow[2 * N - 1] * cx->marg[2 * N - 1][2] +
                         mrow[2 * N] * cx->marg[2 * N][2];
            }
            if (!ok[N]) {
                continue;
            }
            const pde_real *x = sol(cx, N);
            pde_real hm = mpart;
            for (int i = 0; i < NCOL(N); i++) {
                hm += arow[i] * x[3 * i + 2];
            }
            const pde_real r = sp[S_H] - hm;
            ss[N] += r * r;
        }
        cnt++;
    }
    for (int N = 0; N <= MAXN; N++) {
        rms[N] = ok[N] && cnt > 0 ? pde_sqrt(ss[N] / (pde_real)cnt) : PDE_R(-1);
    }
}

/* The curves of a solution in the local frame: ring s, ring t (mode n: cos, sin), centre. */
static void solution_curves(const fitctx *cx, int N, pde_real ring[2][MAXN + 1][2][3],
                            pde_real centre[3])
{
    const pde_real *x = sol(cx, N);
    for (int c = 0; c < 3; c++) {
        ring[0][0][0][c] = x[c];
        ring[1][0][0][c] = x[3 + c];
        ring[0][0][1][c] = ring[1][0][1][c] = PDE_R(0);
        centre[c] = x[6 + c];
        for (int n = 1; n <= N; n++) {
            const pde_real *xn = x + 3 * (3 + 4 * (n - 1));
            ring[0][n][0][c] = xn[c];
            ring[1][n][0][c] = xn[3 + c];
            ring[0][n][1][c] = xn[6 + c];
            ring[1][n][1][c] = xn[9 + c];
        }
    }
}

/* Local curve coefficients -> camera frame (k = the curve's Fourier terms, mode 0's
 * cosine term a position). */
static void curve_to_cam(const frame *f, int N, pde_real loc[MAXN + 1][2][3],
                         pde_real cam[MAXN + 1][2][3])
{
    for (int n = 0; n <= N; n++) {
        for (int h = 0; h < 2; h++) {
            vec_to_cam(f, loc[n][h], cam[n][h]);
        }
    }
    for (int c = 0; c < 3; c++) {
        cam[0][0][c] += f->o[c];
        cam[0][1][c] = PDE_R(0);
    }
}

/* Samples a curve's series (modes 0..N) at M points into xyz. */
static void curve_samples(int N, pde_real cam[MAXN + 1][2][3], int M, pde_real *xyz)
{
    for (int j = 0; j < M; j++) {
        pde_real s1, c1;
        pde_sincos(PDE_TWO_PI * (pde_real)j / (pde_real)M, &s1, &c1);
        pde_real cn = c1, sn = s1;
        for (int c = 0; c < 3; c++) {
            xyz[3 * j + c] = cam[0][0][c];
        }
        for (int n = 1; n <= N; n++) {
            for (int c = 0; c < 3; c++) {
                xyz[3 * j + c] += cam[n][0][c] * cn + cam[n][1][c] * sn;
            }
            const pde_real cn1 = cn * c1 - sn * s1;
            sn = sn * c1 + cn * s1;
            cn = cn1;
        }
    }
}

/* Builds patch which (0 bed, 1 lid) of N modes from the current solution sol(N), with
 * its camera-frame curves in mc (margin), rc[2], cc. */
static int build_patch(fitctx *cx, int N, int which, pde_real mc[MAXN + 1][2][3],
                       pde_real rc[2][MAXN + 1][2][3], pde_real cc[3])
{
    pde_real ring[2][MAXN + 1][2][3], centre[3];
    solution_curves(cx, N, ring, centre);
    curve_to_cam(&cx->fr, N, ring[0], rc[0]);
    curve_to_cam(&cx->fr, N, ring[1], rc[1]);
    pde_real d[3];
    vec_to_cam(&cx->fr, centre, d);
    for (int c = 0; c < 3; c++) {
        cc[c] = d[c] + cx->fr.o[c];
    }
    const int M = 2 * N + 2;
    pde_real *s0 = cx->curves, *s1 = s0 + 3 * M, *s2 = s1 + 3 * M;
    curve_samples(N, mc, M, s0);
    curve_samples(N, rc[0], M, s1);
    curve_samples(N, rc[1], M, s2);
    const pde_bw_curve cv[4] = {{s0, M}, {s1, M}, {s2, M}, {cc, 1}};
    return pde_bw_solve(cx->plan, cv, PDE_BW_NO_REMAINDER, NULL, 0, cx->solve_work,
                        cx->solve_bytes, cx->patch[which]);
}

/* The height refit at N with the parameters corrected to the fitted in-plane map of
 * patch which (Newton from the construction's), then the patch rebuilt. */
static int correct(fitctx *cx, pde_real *S, long long n, int N, int which,
                   pde_real mc[MAXN + 1][2][3], pde_real rc[2][MAXN + 1][2][3],
                   pde_real cc[3])
{
    profile pr = {N, cx->prof_t};
    int err = profile_build(&pr, cx->patch[which], &cx->fr);
    if (err) {
        return err;
    }
    for (long long s = 0; s < n; s++) {
        pde_real *sp = S + s * SW, X[3];
        if (sp[S_W] != PDE_R(0) &&
            invert_plane(&pr, sp, cx->tol, &sp[S_U], &sp[S_V], X) == 2) {
            sp[S_W] = PDE_R(0); /* beyond the fitted margin */
        }
    }
    long long used;
    accumulate(cx, S, n, 1, N, false, &used);
    if (used < 3 * NCOL(N)) {
        return PDE_EEMPTY;
    }
    err = solve_block(cx, N, false, 2, 2, NULL);
    if (err) {
        return err;
    }
    return build_patch(cx, N, which, mc, rc, cc);
}

/* ---- margin ---------------------------------------------------------------------------- */

/* Distinct consecutive vertices: index of the next vertex after k differing from it. */
static bool same3(const pde_real *a, const pde_real *b)
{
    return a[0] == b[0] && a[1] == b[1] && a[2] == b[2];
}

/* Frame of the margin: o = perimeter-weighted centroid, e3 = unit vector area towards
 * the hint, e1/e2 completed; *perim the 3D length. */
static int margin_frame(const pde_real *m, int K, const pde_real hint[3], frame *f,
                        pde_real *perim)
{
    for (int k = 0; k < 3 * K; k++) {
        if (!pde_isfinite(m[k])) {
            return PDE_EDOM;
        }
    }
    int nd = 0;
    pde_real L = PDE_R(0), cen[3] = {0, 0, 0}, S[3] = {0, 0, 0};
    const pde_real *p0 = m;
    for (int k = 0; k < K; k++) {
        const pde_real *a = m + 3 * k, *b = m + 3 * ((k + 1) % K);
        if (same3(a, b)) {
            continue;
        }
        nd++;
        const pde_real e[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
        const pde_real len = norm3(e);
        L += len;
        const pde_real ra[3] = {a[0] - p0[0], a[1] - p0[1], a[2] - p0[2]};
        const pde_real rb[3] = {b[0] - p0[0], b[1] - p0[1], b[2] - p0[2]};
        pde_real x[3];
        cross3(ra, rb, x);
        for (int c = 0; c < 3; c++) {
            cen[c] += len * PDE_R(0.5) * (ra[c] + rb[c]);
            S[c] += PDE_R(0.5) * x[c];
        }
    }
    if (nd < 3 || !(L > PDE_R(0))) {
        return nd < 3 ? PDE_EINVAL : PDE_EDEGEN;
    }
    const pde_real area = norm3(S);
    /* less than 1e-4 of the disc with that perimeter: a curve, not a margin */
    if (!(area > PDE_R(1e-4) * L * L / (PDE_R(4) * PDE_PI))) {
        return PDE_EDEGEN;
    }
    for (int c = 0; c < 3; c++) {
        f->o[c] = p0[c] + cen[c] / L;
        f->e[2][c] = S[c] / area;
    }
    pde_real h[3] = {hint[0], hint[1], hint[2]};
    if (h[0] == PDE_R(0) && h[1] == PDE_R(0) && h[2] == PDE_R(0)) {
        for (int c = 0; c < 3; c++) {
            h[c] = -f->o[c];
        }
    }
    if (dot3(h, f->e[2]) < PDE_R(0)) {
        for (int c = 0; c < 3; c++) {
            f->e[2][c] = -f->e[2][c];
        }
    }
    complete_frame(f);
    *perim = L;
    return 0;
}

/* Area moments of the margin projected on the plane (local xi, eta), each times a
 * constant: mo[0] = 2 area, mo[1], mo[2] = 6 area x centroid, mo[3], mo[4], mo[5] =
 * 12 int xi^2, 12 int eta^2, 24 int xi eta. */
static void margin_moments(const pde_real *m, int K, const frame *f, pde_real mo[6])
{
    for (int i = 0; i < 6; i++) {
        mo[i] = PDE_R(0);
    }
    for (int k = 0; k < K; k++) {
        pde_real a[3], b[3];
        to_local(f, m + 3 * k, a);
        to_local(f, m + 3 * ((k + 1) % K), b);
        const pde_real cr = a[0] * b[1] - b[0] * a[1];
        mo[0] += cr;
        mo[1] += cr * (a[0] + b[0]);
        mo[2] += cr * (a[1] + b[1]);
        mo[3] += cr * (a[0] * a[0] + a[0] * b[0] + b[0] * b[0]);
        mo[4] += cr * (a[1] * a[1] + a[1] * b[1] + b[1] * b[1]);
        mo[5] += cr * (a[0] * b[1] + PDE_R(2) * a[0] * a[1] + PDE_R(2) * b[0] * b[1] + b[0] * a[1]);
    }
}

/* Turns e1, e2 to the principal axes of the projected margin (its area's second
 * moments about its area centroid, e1 the major axis, towards the camera's +x) and
 * returns the scales ka, kb (ka kb = 1) that make its inertia ellipse a circle: the
 * "normalised" in-plane coordinates (ka xi, kb eta), whose polar angle is v. */
static void margin_axes(const pde_real *m, int K, frame *f, pde_real *ka, pde_real *kb)
{
    pde_real mo[6];
    margin_moments(m, K, f, mo);
    const pde_real A = mo[0], area = PDE_R(0.5) * A;
    const pde_real gx = mo[1] / (PDE_R(3) * A), gy = mo[2] / (PDE_R(3) * A);
    const pde_real ixx = mo[3] / PDE_R(12) / area - gx * gx;
    const pde_real iyy = mo[4] / PDE_R(12) / area - gy * gy;
    const pde_real ixy = mo[5] / PDE_R(24) / area - gx * gy;
    const pde_real tr = PDE_R(0.5) * (ixx + iyy);
    const pde_real dd = pde_sqrt(PDE_R(0.25) * (ixx - iyy) * (ixx - iyy) + ixy * ixy);
    const pde_real l1 = tr + dd, l2 = pde_fmax(tr - dd, PDE_R(1e-6) * l1);
    const pde_real phi = PDE_R(0.5) * pde_atan2(PDE_R(2) * ixy, ixx - iyy);
    pde_real sp, cp;
    pde_sincos(phi, &sp, &cp);
    pde_real e1[3], e2[3];
    for (int c = 0; c < 3; c++) {
        e1[c] = cp * f->e[0][c] + sp * f->e[1][c];
    }
    if (e1[0] < PDE_R(0)) {
        for (int c = 0; c < 3; c++) {
            e1[c] = -e1[c];
        }
    }
    cross3(f->e[2], e1, e2);
    for (int c = 0; c < 3; c++) {
        f->e[0][c] = e1[c];
        f->e[1][c] = e2[c];
    }
    /* sqrt(l1) : sqrt(l2) is the inertia ellipse's aspect */
    const pde_real q = pde_sqrt(pde_sqrt(l1 / l2));
    *ka = PDE_R(1) / q;
    *kb = q;
}

/* Area centroid of the margin projected on the plane (local xi, eta). */
static void margin_area_centroid(const pde_real *m, int K, const frame *f, pde_real c[2])
{
    pde_real mo[6];
    margin_moments(m, K, f, mo);
    c[0] = mo[1] / (PDE_R(3) * mo[0]);
    c[1] = mo[2] / (PDE_R(3) * mo[0]);
}

static pde_real wrap_pi(pde_real d)
{
    while (d > PDE_PI) {
        d -= PDE_TWO_PI;
    }
    while (d <= -PDE_PI) {
        d += PDE_TWO_PI;
    }
    return d;
}

/* One margin edge in normalised coordinates relative to the centre: its end points
 * (2D, with heights) and polar angles. 1 when usable, 0 for a zero-length edge,
 * PDE_EUNSUP when the centre lies on it. */
typedef struct medge {
    pde_real a[3], b[3];    /* normalised xi', eta' relative to c, and h */
    pde_real fa, d;         /* angle of a, signed angular span to b */
} medge;

static int margin_edge(const pde_real *m, int K, int k, const frame *f, const pde_real c[2],
                       pde_real ka, pde_real kb, medge *e)
{
    const pde_real *ma = m + 3 * k, *mb = m + 3 * ((k + 1) % K);
    if (same3(ma, mb)) {
        return 0;
    }
    to_local(f, ma, e->a);
    to_local(f, mb, e->b);
    e->a[0] = ka * (e->a[0] - c[0]);
    e->a[1] = kb * (e->a[1] - c[1]);
    e->b[0] = ka * (e->b[0] - c[0]);
    e->b[1] = kb * (e->b[1] - c[1]);
    if (!(pde_hypot(e->a[0], e->a[1]) > PDE_R(0)) || !(pde_hypot(e->b[0], e->b[1]) > PDE_R(0))) {
        return PDE_EUNSUP;
    }
    e->fa = pde_atan2(e->a[1], e->a[0]);
    e->d = wrap_pi(pde_atan2(e->b[1], e->b[0]) - e->fa);
    if (pde_fabs(e->d) > PDE_PI - PDE_R(1e-4)) {
        return PDE_EUNSUP; /* the centre is on this edge */
    }
    return 1;
}

/* The point of an edge on the ray at angle th (within its span): x, y (normalised), the
 * edge parameter lam, and the radius r. */
static void edge_at(const medge *e, pde_real th, pde_real *x, pde_real *y, pde_real *lam,
                    pde_real *r)
{
    pde_real sd, cd;
    pde_sincos(th, &sd, &cd);
    const pde_real e0 = e->b[0] - e->a[0], e1 = e->b[1] - e->a[1];
    const pde_real den = cd * e1 - sd * e0;
    pde_real l = den != PDE_R(0) ? (e->a[0] * sd - e->a[1] * cd) / den : PDE_R(0);
    l = pde_fmin(PDE_R(1), pde_fmax(PDE_R(0), l));
    *x = e->a[0] + l * e0;
    *y = e->a[1] + l * e1;
    *lam = l;
    *r = *x * cd + *y * sd;
}

/* Resamples the margin on M rays from the centre c (local xi, eta) at the angles
 * theta_j = 2 pi j / M of the normalised coordinates (ka xi, kb eta). The radius R[j]
 * keeps the area the margin sweeps in the bin |theta - theta_j| < pi / M,
 * R_j^2 = 2 area_j / bin (so the resampled margin encloses the polygon's area, and an
 * outline that zig-zags a little is averaged, not enveloped); the height of P[j] is the
 * margin's at its crossing of ray j nearest R[j]. PDE_EUNSUP when the margin does not
 * wind once round c, or folds back along some ray by more than 10% of its radius (not
 * star-shaped about c). P[j] is local, relative to c in xi, eta. */
static int margin_rays(const pde_real *m, int K, const frame *f, const pde_real c[2],
                       pde_real ka, pde_real kb, int M, pde_real *R, pde_real *P)
{
    const pde_real hstep = PDE_TWO_PI / (pde_real)M;
    for (int j = 0; j < M; j++) {
        R[j] = PDE_R(0);
    }
    /* pass 1: the area swept in each bin, edges split at the bin boundaries */
    pde_real wind = PDE_R(0);
    for (int k = 0; k < K; k++) {
        medge e;
        const int got = margin_edge(m, K, k, f, c, ka, kb, &e);
        if (got < 0) {
            return got;
        }
        if (got == 0) {
            continue;
        }
        wind += e.d;
        const pde_real lo = e.d >= PDE_R(0) ? e.fa : e.fa + e.d;
        const pde_real hi = e.d >= PDE_R(0) ? e.fa + e.d : e.fa;
        /* boundaries (q + 1/2) h inside (lo, hi), walked from lo */
        pde_real th0 = lo, x0, y0, l0, r0;
        edge_at(&e, th0, &x0, &y0, &l0, &r0);
        int q = (int)pde_floor(lo / hstep - PDE_R(0.5)) + 1;
        for (;;) {
            pde_real th1 = ((pde_real)q + PDE_R(0.5)) * hstep;
            const bool last = !(th1 < hi);
            if (last) {
                th1 = hi;
            }
            pde_real x1, y1, l1, r1;
            edge_at(&e, th1, &x1, &y1, &l1, &r1);
            /* the sub-edge lies in bin q (angles ((q - 1/2) h, (q + 1/2) h)) */
            int jb = q % M;
            if (jb < 0) {
                jb += M;
            }
            const pde_real tri = PDE_R(0.5) * (x0 * y1 - x1 * y0);
            /* walked from lo: the edge's own direction when d >= 0, against it else */
            R[jb] += e.d >= PDE_R(0) ? tri : -tri;
            if (last) {
                break;
            }
            x0 = x1;
            y0 = y1;
            q++;
        }
    }
    if (pde_fabs(pde_fabs(wind) - PDE_TWO_PI) > PDE_R(0.1)) {
        return PDE_EUNSUP; /* c outside the margin, or the margin winds twice */
    }
    const pde_real sgn = wind > PDE_R(0) ? PDE_R(1) : PDE_R(-1);
    for (int j = 0; j < M; j++) {
        const pde_real area = sgn * R[j];
        if (!(area > PDE_R(0))) {
            return PDE_EUNSUP;
        }
        R[j] = pde_sqrt(PDE_R(2) * area / hstep);
        P[3 * j] = PDE_R(-1); /* the best crossing's distance from R[j], below */
    }
    /* pass 2: the crossings of every ray: the fold-back test and the heights */
    for (int k = 0; k < K; k++) {
        medge e;
        if (margin_edge(m, K, k, f, c, ka, kb, &e) != 1) {
            continue;
        }
        const pde_real lo = e.d >= PDE_R(0) ? e.fa : e.fa + e.d;
        const pde_real hi = e.d >= PDE_R(0) ? e.fa + e.d : e.fa;
        const int jlo = (int)pde_floor(lo / hstep), jhi = (int)pde_floor(hi / hstep) + 1;
        for (int jj = jlo; jj <= jhi; jj++) {
            const pde_real th = (pde_real)jj * hstep;
            if (th < lo || th > hi) {
                continue;
            }
            int j = jj % M;
            if (j < 0) {
                j += M;
            }
            pde_real x, y, lam, r;
            edge_at(&e, th, &x, &y, &lam, &r);
            const pde_real dev = pde_fabs(r - R[j]);
            if (dev > PDE_R(0.1) * R[j]) {
                return PDE_EUNSUP;
            }
            if (P[3 * j] < PDE_R(0) || dev < P[3 * j]) {
                P[3 * j] = dev;
                P[3 * j + 2] = e.a[2] + lam * (e.b[2] - e.a[2]);
            }
        }
    }
    for (int j = 0; j < M; j++) {
        if (P[3 * j] < PDE_R(0)) {
            return PDE_EUNSUP; /* a ray the margin never crosses */
        }
        pde_real sd, cd;
        pde_sincos((pde_real)j * hstep, &sd, &cd);
        P[3 * j] = R[j] * cd / ka;
        P[3 * j + 1] = R[j] * sd / kb;
    }
    return 0;
}

/* ---- parameters and workspace ---------------------------------------------------------- */

void pde_model_params_default(pde_model_params *p)
{
    if (p != NULL) {
        pde_memset(p, 0, sizeof *p);
    }
}

/* The parameters in force, in the internal form: each zero field of in (every field when
 * in is NULL) replaced by its default, and the "off" / "all" / "chosen" encodings of the
 * header turned into radial = -1 (chosen), rms_abs_mm = 0 (off), rms_points = 0 (all),
 * solid_nu = 0 (skipped). Returns 0 or PDE_EINVAL (a fixed radial k below 0). */
static int params_resolve(const pde_model_params *in, pde_model_params *p)
{
    if (in != NULL) {
        *p = *in;
    } else {
        pde_memset(p, 0, sizeof *p);
    }
    if (p->n_min == 0) {
        p->n_min = 2;
    }
    if (p->n_max == 0) {
        p->n_max = p->n_min > 10 ? p->n_min : 10;
    }
    if (p->a == PDE_R(0)) {
        p->a = PDE_R(0.25);
    }
    if (p->s == PDE_R(0)) {
        p->s = PDE_R(1.0 / 3.0);
    }
    if (p->t == PDE_R(0)) {
        p->t = PDE_R(2.0 / 3.0);
    }
    if (p->radial_fixed) {
        if (p->radial < PDE_R(0)) {
            return PDE_EINVAL;
        }
    } else {
        p->radial = PDE_R(-1);
    }
    if (p->rms_rel == PDE_R(0)) {
        p->rms_rel = PDE_R(0.05);
    }
    if (p->rms_abs_mm == PDE_R(0)) {
        p->rms_abs_mm = PDE_R(0.01);
    } else if (p->rms_abs_mm < PDE_R(0)) {
        p->rms_abs_mm = PDE_R(0);
    }
    if (p->margin_tol_mm == PDE_R(0)) {
        p->margin_tol_mm = PDE_R(0.05);
    }
    if (p->fit_points == 0) {
        p->fit_points = 2048;
    }
    if (p->rms_points == 0) {
        p->rms_points = 4096;
    } else if (p->rms_points < 0) {
        p->rms_points = 0;
    }
    if (p->margin_samples == 0) {
        p->margin_samples = 256;
    }
    if (p->density_g_cm3 == PDE_R(0)) {
        p->density_g_cm3 = PDE_R(1.05);
    }
    if (p->solid_nu < 0) {
        p->solid_nu = 0;
    } else {
        if (p->solid_nu == 0) {
            p->solid_nu = 8;
        }
        if (p->solid_nv == 0) {
            p->solid_nv = 32;
        }
        if (p->solid_nw == 0) {
            p->solid_nw = 4;
        }
    }
    if (p->quad_nq == 0) {
        p->quad_nq = 16;
    }
    return 0;
}

static int params_check(const pde_model_params *p)
{
    const pde_real r[9] = {p->a, p->s, p->t, p->radial, p->rms_rel, p->rms_abs_mm,
                           p->density_g_cm3, p->axis_hint[0] + p->axis_hint[1] + p->axis_hint[2],
                           p->margin_tol_mm};
    for (int i = 0; i < 9; i++) {
        if (!pde_isfinite(r[i])) {
            return PDE_EDOM;
        }
    }
    if (p->n_min < 1 || p->n_max < p->n_min || p->n_max > MAXN) {
        return PDE_EINVAL;
    }
    if (!(p->a > PDE_R(0)) || !(p->a * (pde_real)p->n_max <= PDE_R(10.0001)) ||
        !(p->s > PDE_R(0)) || !(p->t > p->s) || !(p->t < PDE_R(1)) ||
        !(p->radial >= PDE_R(-1)) || !(p->radial <= PDE_R(1)) ||
        (p->radial < PDE_R(0) && p->radial != PDE_R(-1)) || !(p->rms_rel >= PDE_R(0)) ||
        !(p->rms_abs_mm >= PDE_R(0)) || !(p->density_g_cm3 > PDE_R(0)) ||
        !(p->margin_tol_mm >= PDE_R(0))) {
        return PDE_EINVAL;
    }
    if (p->fit_points < 64 || p->fit_points > (1 << 20) || p->rms_points < 0 || p->centre < 0 || p->centre > 2 ||
        p->margin_samples < 32 || p->margin_samples > 1024 ||
        p->margin_samples < 4 * p->n_max + 4) {
        return PDE_EINVAL;
    }
    if (p->solid_nu != 0 && pde_bw_solid_workspace_size(p->solid_nu, p->solid_nv,
                                                        p->solid_nw) == 0) {
        return PDE_EINVAL;
    }
    if (p->quad_nq < 0 || p->quad_nq > PDE_BW_MAX_QUAD || p->quad_nv < 0 ||
        (p->quad_nv > 0 && p->quad_nv < 3)) {
        return PDE_EINVAL;
    }
    return 0;
}

size_t pde_model_solid_workspace_size(int nu, int nv, int nw)
{
    const size_t mg = pde_bw_solid_workspace_size(nu, nv, nw);
    if (mg == 0) {
        return 0;
    }
    const size_t nodes = (size_t)(nu + 1) * (size_t)nv * (size_t)(nw + 1);
    return pde_align_up(3u * nodes * sizeof(pde_real)) + pde_align_up(mg);
}

size_t pde_model_rms_workspace_size(int N)
{
    if (N < 1 || N > MAXN) {
        return 0;
    }
    carve c = {NULL, 0};
    (void)take_r(&c, profile_reals(N));
    (void)take_r(&c, 3u * RMS_RAYS);
    (void)take_r(&c, 2u * RMS_RADII);
    return c.off;
}

/* Carves the fit's workspace (base NULL: only sizes it). */
static size_t fit_layout(const pde_model_params *p, void *base, fitctx *cx)
{
    carve c = {(unsigned char *)base, 0};
    const int nmax = p->n_max, nc = NCOL(nmax), nm = NMC(nmax), M = p->margin_samples;
    cx->R = take_r(&c, (size_t)M);
    cx->P = take_r(&c, 3u * (size_t)M);
    cx->card = take_r(&c, (size_t)TN * (size_t)(nmax + 1) * 8u);
    cx->G = take_r(&c, (size_t)nc * (size_t)nc);
    cx->Am = take_r(&c, (size_t)nc * (size_t)nm);
    cx->Ap = take_r(&c, (size_t)nc * 3u);
    cx->X = take_r(&c, (size_t)(nmax + 1) * MAXCOL * 3u);
    cx->B = take_r(&c, (size_t)nc * (size_t)nc);
    cx->rhs = take_r(&c, (size_t)nc * 3u);
    cx->cw_bytes = pde_linalg_cond1_workspace_size(nc);
    cx->cw = take(&c, cx->cw_bytes);
    cx->piv = (int *)take(&c, (size_t)nc * sizeof(int));
    /* the profile table of the fit and the RMS check's workspace are used in turn, and
     * the gathered samples are dead when the solid map runs: each pair shares memory */
    cx->rms_bytes = pde_model_rms_workspace_size(nmax);
    cx->rms_work = take(&c, cx->rms_bytes);
    cx->prof_t = (pde_real *)cx->rms_work;
    cx->solid_bytes = p->solid_nu != 0
                          ? pde_model_solid_workspace_size(p->solid_nu, p->solid_nv, p->solid_nw)
                          : 0;
    const size_t sbytes = (size_t)p->fit_points * SW * sizeof(pde_real);
    cx->S = (pde_real *)take(&c, sbytes > cx->solid_bytes ? sbytes : cx->solid_bytes);
    cx->solid_work = cx->solid_bytes ? (void *)cx->S : NULL;
    cx->plan = (pde_bw_plan *)take(&c, sizeof(pde_bw_plan));
    cx->patch[0] = (pde_bw_patch *)take(&c, sizeof(pde_bw_patch));
    cx->patch[1] = (pde_bw_patch *)take(&c, sizeof(pde_bw_patch));
    cx->curves = take_r(&c, 9u * (size_t)(2 * nmax + 2));
    cx->solve_bytes = pde_bw_solve_workspace_size(2 * nmax + 2);
    cx->solve_work = take(&c, cx->solve_bytes);
    return c.off;
}

size_t pde_model_workspace_size(const pde_model_params *params)
{
    pde_model_params d;
    const pde_model_params *p = &d;
    if (params_resolve(params, &d) || params_check(p)) {
        return 0;
    }
    fitctx cx;
    return fit_layout(p, NULL, &cx) + PDE_ALIGN;
}

/* ---- solid mass ------------------------------------------------------------------------ */

int pde_model_solid_mass(const pde_bw_patch *lid, const pde_bw_patch *bed, int nu, int nv,
                         int nw, pde_real density_g_cm3, void *work, size_t work_bytes,
                         pde_real *mass_g, pde_real *fold)
{
    if (lid == NULL || bed == NULL || mass_g == NULL || work == NULL) {
        return PDE_EINVAL;
    }
    if (!pde_isfinite(density_g_cm3)) {
        return PDE_EDOM;
    }
    if (!(density_g_cm3 > PDE_R(0))) {
        return PDE_EINVAL;
    }
    const size_t need = pde_model_solid_workspace_size(nu, nv, nw);
    if (need == 0) {
        return PDE_EINVAL;
    }
    if (work_bytes < need) {
        return PDE_ENOSPC;
    }
    carve c = {(unsigned char *)work, 0};
    const size_t nodes = (size_t)(nu + 1) * (size_t)nv * (size_t)(nw + 1);
    pde_real *xyz = take_r(&c, 3u * nodes);
    const size_t mg = pde_bw_solid_workspace_size(nu, nv, nw);
    void *mgw = take(&c, mg);
    const pde_bw_patch *lp[1] = {lid}, *bp[1] = {bed};
    const pde_bw_chain lch = {lp, 1}, bch = {bp, 1};
    int err = pde_bw_solid_map(&lch, &bch, nu, nv, nw, xyz, mgw, mg, NULL);
    if (err) {
        return err;
    }
    pde_real mass, vol, fl;
    err = pde_bw_solid_mass(xyz, nu, nv, nw, density_g_cm3 * PDE_R(1e-3), &mass, &vol, &fl);
    if (err == PDE_EDEGEN) { /* a wound with no volume: no mass */
        mass = vol = fl = PDE_R(0);
        err = 0;
    }
    if (err) {
        return err;
    }
    /* signed like the enclosed volume: det J > 0 for a bed behind its lid */
    *mass_g = vol < PDE_R(0) ? -mass : mass;
    if (fold != NULL) {
        *fold = fl;
    }
    return 0;
}

/* ---- coefficients ---------------------------------------------------------------------- */

int pde_model_patch_export(const pde_bw_patch *patch, pde_real *coef, int cap)
{
    if (patch == NULL || coef == NULL || patch->N < 1 || patch->N > MAXN) {
        return PDE_EINVAL;
    }
    const int N = patch->N;
    if (cap < PDE_MODEL_COEFS(N)) {
        return PDE_ENOSPC;
    }
    int o = 0;
    for (int n = 0; n <= N; n++) {
        const int rows = n == 0 ? 4 : 8;
        for (int r = 0; r < rows; r++) {
            for (int c = 0; c < 3; c++) {
                coef[o++] = patch->coef[n][r][c];
            }
        }
    }
    return 0;
}

int pde_model_patch_import(pde_bw_patch *patch, pde_real a, int N, const pde_real *coef)
{
    if (patch == NULL || coef == NULL || N < 1 || N > MAXN) {
        return PDE_EINVAL;
    }
    pde_real full[(MAXN + 1) * 24];
    int o = 0;
    for (int n = 0; n <= N; n++) {
        for (int r = 0; r < 8; r++) {
            for (int c = 0; c < 3; c++) {
                full[(n * 8 + r) * 3 + c] = (n == 0 && r >= 4) ? PDE_R(0) : coef[o++];
            }
        }
    }
    return pde_bw_patch_from_coef(patch, a, N, full);
}

/* ---- reconstruction RMS ---------------------------------------------------------------- */

/* Values of modes 0..N at u (local frame not applied): C[n], S[n] camera frame. */
static int patch_modes_at(const pde_bw_patch *patch, pde_real u, pde_real C[][3],
                          pde_real S[][3])
{
    for (int n = 0; n <= patch->N; n++) {
        pde_real phi[4];
        int err = pde_bw_basis(patch->a, n, u, 0, phi);
        if (err) {
            return err;
        }
        for (int c = 0; c < 3; c++) {
            C[n][c] = S[n][c] = PDE_R(0);
            for (int i = 0; i < 4; i++) {
                C[n][c] += phi[i] * patch->coef[n][i][c];
                S[n][c] += phi[i] * patch->coef[n][4 + i][c];
            }
        }
    }
    return 0;
}

/* pde_model_rms with the number of valid samples known (nvalid >= 0) or to count (-1). */
static int rms_core(const pde_bw_patch *patch, const pde_model_cloud *cloud, long long nvalid,
                    int max_points, void *work, size_t work_bytes, pde_model_rms_info *out);

int pde_model_rms(const pde_bw_patch *patch, const pde_model_cloud *cloud, int max_points,
                  void *work, size_t work_bytes, pde_model_rms_info *out)
{
    return rms_core(patch, cloud, -1, max_points, work, work_bytes, out);
}

static int rms_core(const pde_bw_patch *patch, const pde_model_cloud *cloud, long long nvalid,
                    int max_points, void *work, size_t work_bytes, pde_model_rms_info *out)
{
    if (patch == NULL || out == NULL || work == NULL || max_points < 0 || patch->N < 1 ||
        patch->N > MAXN || !(patch->a > PDE_R(0))) {
        return PDE_EINVAL;
    }
    int err = cloud_check(cloud);
    if (err) {
        return err;
    }
    const int N = patch->N;
    if (work_bytes < pde_model_rms_workspace_size(N)) {
        return PDE_ENOSPC;
    }
    carve wc = {(unsigned char *)work, 0};
    profile pr = {N, take_r(&wc, profile_reals(N))};
    pde_real *ray = take_r(&wc, 3u * RMS_RAYS);   /* theta (unwrapped), r, v */
    pde_real *rad = take_r(&wc, 2u * RMS_RADII);  /* mean radius fraction, u */

    /* frame from the patch: axis = vector area of the u = 0 curve, origin = centre */
    pde_real C[MAXN + 1][3], S[MAXN + 1][3];
    err = patch_modes_at(patch, PDE_R(0), C, S);
    if (err) {
        return err;
    }
    frame f;
    pde_real A[3] = {0, 0, 0}, perim2 = PDE_R(0);
    for (int n = 1; n <= N; n++) {
        pde_real x[3];
        cross3(C[n], S[n], x);
        for (int c = 0; c < 3; c++) {
            A[c] += PDE_PI * (pde_real)n * x[c];
        }
        perim2 += (pde_real)(n * n) * (dot3(C[n], C[n]) + dot3(S[n], S[n]));
    }
    const pde_real an = norm3(A);
    /* |A| against the disc with the same mean-square speed: a margin, not a curve */
    if (!(an > PDE_R(1e-4) * PDE_PI * perim2) || !pde_isfinite(an)) {
        return PDE_EINVAL;
    }
    for (int c = 0; c < 3; c++) {
        f.e[2][c] = A[c] / an;
    }
    complete_frame(&f);
    err = patch_modes_at(patch, PDE_R(1), C, S);
    if (err) {
        return err;
    }
    for (int c = 0; c < 3; c++) {
        f.o[c] = C[0][c];
    }
    err = profile_build(&pr, patch, &f);
    if (err) {
        return err;
    }
    /* the margin's polar angle and radius against v, for the initial guess */
    pde_real scale = PDE_R(0);
    for (int j = 0; j < RMS_RAYS; j++) {
        const pde_real v = PDE_TWO_PI * (pde_real)j / (pde_real)RMS_RAYS;
        pde_real X[3], Xu[3], Xv[3];
        pde_real sv, cv;
        pde_sincos(v, &sv, &cv);
        profile_eval(&pr, PDE_R(0), cv, sv, 2, X, Xu, Xv);
        pde_real th = pde_atan2(X[1], X[0]);
        if (j > 0) {
            th = ray[3 * (j - 1)] + wrap_pi(th - ray[3 * (j - 1)]);
        }
        ray[3 * j] = th;
        ray[3 * j + 1] = pde_hypot(X[0], X[1]);
        ray[3 * j + 2] = v;
        scale = pde_fmax(scale, ray[3 * j + 1]);
    }
    if (!(ray[3 * (RMS_RAYS - 1)] > ray[0])) {
        return PDE_EINVAL; /* not counter-clockwise about its own axis: cannot be */
    }
    for (int i = 0; i < RMS_RADII; i++) {
        const pde_real u = (pde_real)i / (pde_real)(RMS_RADII - 1);
        pde_real fsum = PDE_R(0);
        for (int j = 0; j < 16; j++) {
            const pde_real v = PDE_TWO_PI * (pde_real)j / PDE_R(16);
            pde_real X[3], Xu[3], Xv[3], X0[3];
            pde_real sv, cv;
            pde_sincos(v, &sv, &cv);
            profile_eval(&pr, u, cv, sv, 2, X, Xu, Xv);
            profile_eval(&pr, PDE_R(0), cv, sv, 2, X0, Xu, Xv);
            fsum += pde_hypot(X[0], X[1]) / pde_hypot(X0[0], X0[1]);
        }
        rad[2 * i] = fsum / PDE_R(16);
        rad[2 * i + 1] = u;
    }
    const pde_real tol = pde_fmax(PDE_R(64) * PDE_REAL_EPS, PDE_R(1e-8)) * scale;

    cursor cu;
    pde_real pt[3], w;
    int got;
    if (nvalid < 0) {
        nvalid = 0;
        cursor_init(&cu, cloud);
        while ((got = cursor_next(&cu, pt, &w)) == 1) {
            nvalid++;
        }
        if (got < 0) {
            return got;
        }
    }
    const long long P = max_points > 0 ? max_points : nvalid;
    pde_real ss = PDE_R(0), sm = PDE_R(0), mx = PDE_R(0);
    long long used = 0, outside = 0, unconv = 0;
    picker pk;
    picker_init(&pk, nvalid, P, nvalid / 2);
    cursor_init(&cu, cloud);
    while ((got = cursor_next(&cu, pt, &w)) == 1) {
        if (!picker_next(&pk)) {
            continue;
        }
        pde_real q[3];
        to_local(&f, pt, q);
        const pde_real r = pde_hypot(q[0], q[1]);
        pde_real th = pde_atan2(q[1], q[0]);
        /* th into [ray[0], ray[0] + 2 pi) */
        while (th < ray[0]) {
            th += PDE_TWO_PI;
        }
        while (th >= ray[0] + PDE_TWO_PI) {
            th -= PDE_TWO_PI;
        }
        int lo = 0, hi = RMS_RAYS; /* ray[3 lo] <= th < ray[3 hi] (hi = RMS_RAYS wraps) */
        while (hi - lo > 1) {
            const int mid = (lo + hi) / 2;
            if (ray[3 * mid] <= th) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        const pde_real th1 = hi < RMS_RAYS ? ray[3 * hi] : ray[0] + PDE_TWO_PI;
        const pde_real r1 = ray[3 * (hi % RMS_RAYS) + 1];
        const pde_real v1 = hi < RMS_RAYS ? ray[3 * hi + 2] : PDE_TWO_PI;
        const pde_real fr = (th - ray[3 * lo]) / (th1 - ray[3 * lo]);
        const pde_real Rm = ray[3 * lo + 1] * (PDE_R(1) - fr) + r1 * fr;
        pde_real v = ray[3 * lo + 2] * (PDE_R(1) - fr) + v1 * fr;
        const pde_real frac = r / Rm;
        if (frac > OUTSIDE_FRACTION) {
            outside++;
            continue;
        }
        pde_real u = PDE_R(1);
        for (int i = 1; i < RMS_RADII; i++) {
            if (rad[2 * i] <= frac) {
                const pde_real f0 = rad[2 * (i - 1)], f1 = rad[2 * i];
                const pde_real s = f0 > f1 ? (f0 - frac) / (f0 - f1) : PDE_R(0);
                u = rad[2 * (i - 1) + 1] + pde_fmin(PDE_R(1), pde_fmax(PDE_R(0), s)) *
                                               (rad[2 * i + 1] - rad[2 * (i - 1) + 1]);
                break;
            }
        }
        if (frac >= rad[0]) {
            u = PDE_R(0);
        }
        /* start inside: where rho'(0) = 0 (k = 1) a fitted margin can bulge outwards by
         * microns before turning in, and Newton from u = 0 would take that branch */
        u = pde_fmax(u, PDE_R(0.02));
        pde_real X[3];
        const int st = invert_plane(&pr, q, tol, &u, &v, X);
        if (st == 2) {
            outside++;
            continue;
        }
        if (st == 1) {
            unconv++;
        }
        const pde_real d = q[2] - X[2];
        ss += d * d;
        sm += d;
        mx = pde_fmax(mx, pde_fabs(d));
        used++;
    }
    if (got < 0) {
        return got;
    }
    if (used == 0) {
        return PDE_EEMPTY;
    }
    out->rms_mm = pde_sqrt(ss / (pde_real)used);
    out->mean_mm = sm / (pde_real)used;
    out->max_abs_mm = mx;
    out->samples = (int)used;
    out->outside = (int)outside;
    out->unconverged = (int)unconv;
    return 0;
}

/* ---- the model ------------------------------------------------------------------------- */

/* Valid samples of a set; and, for the bed, the centre estimates in frame f. */
typedef struct centre_acc {
    pde_real wsum, wx, wy;  /* depth-weighted */
    pde_real dmax;          /* largest depth */
    pde_real dx, dy;        /* deepest 10%: sums */
    long long dn;
} centre_acc;

static int count_samples(const pde_model_cloud *cl, const frame *f, centre_acc *ca,
                         long long *n)
{
    cursor cu;
    cursor_init(&cu, cl);
    pde_real pt[3], w;
    long long cnt = 0;
    int got;
    while ((got = cursor_next(&cu, pt, &w)) == 1) {
        cnt++;
        if (ca != NULL) {
            pde_real q[3];
            to_local(f, pt, q);
            const pde_real d = -q[2];
            if (d > PDE_R(0)) {
                ca->wsum += d;
                ca->wx += d * q[0];
                ca->wy += d * q[1];
            }
            ca->dmax = pde_fmax(ca->dmax, d);
        }
    }
    if (got < 0) {
        return got;
    }
    *n = cnt;
    return 0;
}

static int deepest_centre(const pde_model_cloud *cl, const frame *f, centre_acc *ca)
{
    cursor cu;
    cursor_init(&cu, cl);
    pde_real pt[3], w;
    int got;
    while ((got = cursor_next(&cu, pt, &w)) == 1) {
        pde_real q[3];
        to_local(f, pt, q);
        if (-q[2] >= PDE_R(0.9) * ca->dmax) {
            ca->dx += q[0];
            ca->dy += q[1];
            ca->dn++;
        }
    }
    return got < 0 ? got : 0;
}

int pde_model_fit(const pde_real *margin, int K, const pde_model_cloud *bed,
                  const pde_model_cloud *lid, const pde_model_params *params, void *work,
                  size_t work_bytes, pde_model *model)
{
    pde_model_params resolved;
    const pde_model_params *p = &resolved;
    if (margin == NULL || model == NULL || K < 3) {
        return PDE_EINVAL;
    }
    int err = params_resolve(params, &resolved);
    if (!err) {
        err = params_check(p);
    }
    if (err) {
        return err;
    }
    err = cloud_check(bed);
    if (!err) {
        err = cloud_check(lid);
    }
    if (err) {
        return err;
    }
    fitctx cx;
    pde_memset(&cx, 0, sizeof cx);
    const size_t need = fit_layout(p, NULL, &cx);
    if (work == NULL || work_bytes < need + PDE_ALIGN) {
        return PDE_ENOSPC;
    }
    /* align the base */
    unsigned char *base = (unsigned char *)work;
    base += (PDE_ALIGN - ((uintptr_t)base % PDE_ALIGN)) % PDE_ALIGN;
    (void)fit_layout(p, base, &cx);
    cx.p = p;
    cx.nmax = p->n_max;
    cx.M = p->margin_samples;

    /* frame from the margin */
    pde_real perim;
    err = margin_frame(margin, K, p->axis_hint, &cx.fr, &perim);
    if (err) {
        return err;
    }
    margin_axes(margin, K, &cx.fr, &cx.ka, &cx.kb);
    cx.scale = perim / PDE_PI;
    cx.tol = pde_fmax(PDE_R(64) * PDE_REAL_EPS, PDE_R(1e-8)) * cx.scale;

    /* valid samples and the centre */
    centre_acc ca = {PDE_R(0), PDE_R(0), PDE_R(0), PDE_R(0), PDE_R(0), PDE_R(0), 0};
    long long nbed, nlid;
    /* the depth sums are for the volume and deepest centres only */
    err = count_samples(bed, &cx.fr, p->centre != PDE_MODEL_CENTRE_AREA ? &ca : NULL, &nbed);
    if (!err) {
        err = count_samples(lid, &cx.fr, NULL, &nlid);
    }
    if (err) {
        return err;
    }
    const long long nmin_samples = pde_imax(32, 4 * NCOL(p->n_min));
    if (nbed < nmin_samples || nlid < nmin_samples) {
        return PDE_EEMPTY;
    }
    pde_real c_area[2], c_try[2] = {PDE_R(0), PDE_R(0)};
    margin_area_centroid(margin, K, &cx.fr, c_area);
    int centre = p->centre;
    if (centre == PDE_MODEL_CENTRE_VOLUME) {
        /* a wound with no depth to speak of (under 1 um on average) has no volume
         * centroid: use the area's */
        if (ca.wsum > PDE_R(1e-3) * (pde_real)nbed) {
            c_try[0] = ca.wx / ca.wsum;
            c_try[1] = ca.wy / ca.wsum;
        } else {
            centre = PDE_MODEL_CENTRE_AREA;
        }
    } else if (centre == PDE_MODEL_CENTRE_DEEPEST) {
        if (ca.dmax > PDE_R(0)) {
            err = deepest_centre(bed, &cx.fr, &ca);
            if (err) {
                return err;
            }
            c_try[0] = ca.dx / (pde_real)ca.dn;
            c_try[1] = ca.dy / (pde_real)ca.dn;
        } else {
            centre = PDE_MODEL_CENTRE_AREA;
        }
    }
    if (centre == PDE_MODEL_CENTRE_AREA) {
        c_try[0] = c_area[0];
        c_try[1] = c_area[1];
    }
    err = margin_rays(margin, K, &cx.fr, c_try, cx.ka, cx.kb, cx.M, cx.R, cx.P);
    if (err == PDE_EUNSUP && centre != PDE_MODEL_CENTRE_AREA) {
        centre = PDE_MODEL_CENTRE_AREA;
        c_try[0] = c_area[0];
        c_try[1] = c_area[1];
        err = margin_rays(margin, K, &cx.fr, c_try, cx.ka, cx.kb, cx.M, cx.R, cx.P);
    }
    if (err) {
        return err;
    }
    /* the frame's origin moves to the centre: o += c e1 + c e2; P is already relative
     * to it in-plane, and heights are unchanged */
    for (int c = 0; c < 3; c++) {
        cx.fr.o[c] += c_try[0] * cx.fr.e[0][c] + c_try[1] * cx.fr.e[1][c];
    }

    /* the margin's Fourier terms (local) */
    const int M = cx.M, nmax = cx.nmax;
    for (int m = 0; m < NMC(nmax); m++) {
        for (int c = 0; c < 3; c++) {
            cx.marg[m][c] = PDE_R(0);
        }
    }
    for (int j = 0; j < M; j++) {
        pde_real s1, c1;
        pde_sincos(PDE_TWO_PI * (pde_real)j / (pde_real)M, &s1, &c1);
        pde_real cn = c1, sn = s1;
        const pde_real *Pj = cx.P + 3 * j;
        for (int c = 0; c < 3; c++) {
            cx.marg[0][c] += Pj[c] / (pde_real)M;
        }
        for (int n = 1; n <= nmax; n++) {
            for (int c = 0; c < 3; c++) {
                cx.marg[2 * n - 1][c] += PDE_R(2) * Pj[c] * cn / (pde_real)M;
                cx.marg[2 * n][c] += PDE_R(2) * Pj[c] * sn / (pde_real)M;
            }
            const pde_real cn1 = cn * c1 - sn * s1;
            sn = sn * c1 + cn * s1;
            cn = cn1;
        }
    }

    /* the margin's truncation error for every N: RMS over the samples */
    pde_real mtrunc[MAXN + 1];
    {
        pde_real ssq[MAXN + 1];
        for (int n = 0; n <= MAXN; n++) {
            ssq[n] = PDE_R(0);
        }
        for (int j = 0; j < M; j++) {
            pde_real s1, c1;
            pde_sincos(PDE_TWO_PI * (pde_real)j / (pde_real)M, &s1, &c1);
            pde_real cn = c1, sn = s1, x[3];
            for (int c = 0; c < 3; c++) {
                x[c] = cx.marg[0][c];
            }
            for (int n = 1; n <= nmax; n++) {
                for (int c = 0; c < 3; c++) {
                    x[c] += cx.marg[2 * n - 1][c] * cn + cx.marg[2 * n][c] * sn;
                }
                const pde_real cn1 = cn * c1 - sn * s1;
                sn = sn * c1 + cn * s1;
                cn = cn1;
                for (int c = 0; c < 3; c++) {
                    const pde_real d = x[c] - cx.P[3 * j + c];
                    ssq[n] += d * d;
                }
            }
        }
        for (int n = 0; n <= MAXN; n++) {
            mtrunc[n] = n >= 1 && n <= nmax ? pde_sqrt(ssq[n] / (pde_real)M) : PDE_R(-1);
        }
    }

    /* cardinal table of modes 0..nmax */
    err = pde_bw_plan_init(cx.plan, p->a, nmax, PDE_BW_POSITIONAL, p->s, p->t);
    if (err) {
        return err;
    }
    {
        const pde_real hstep = PDE_R(1) / (pde_real)(TN - 1);
        for (int i = 0; i < TN; i++) {
            const pde_real u = (pde_real)i * hstep;
            for (int n = 0; n <= nmax; n++) {
                pde_real g[4], gd[4];
                err = pde_bw_cardinal(cx.plan, n, u, 0, g);
                if (!err) {
                    err = pde_bw_cardinal(cx.plan, n, u, 1, gd);
                }
                if (err) {
                    return err;
                }
                pde_real *dst = cx.card + ((size_t)i * (size_t)(nmax + 1) + (size_t)n) * 8u;
                for (int k = 0; k < 4; k++) {
                    dst[2 * k] = g[k];
                    dst[2 * k + 1] = gd[k] * hstep;
                }
            }
        }
    }

    /* the fit samples, evenly spread over the valid ones */
    pde_real *S = cx.S;
    long long nS, outside;
    err = gather(&cx, bed, nbed, p->fit_points, S, p->fit_points, &nS, &outside);
    if (err) {
        return err;
    }
    if (nS < nmin_samples) {
        return PDE_EEMPTY;
    }

    /* the radial profile: given, or the best of 0, 1/2, 1 by a trial fit at a middle N
     * on every 4th fit sample */
    long long used;
    pde_real kappa = p->radial;
    if (kappa < PDE_R(0)) {
        const int Nt = pde_imax(p->n_min, pde_imin(nmax, 6));
        const int step = nS >= 4 * 3 * NCOL(Nt) ? 4 : 1;
        pde_real best_rms = PDE_REAL_MAX;
        for (int q = 0; q < 3; q++) {
            cx.kappa = PDE_R(0.5) * (pde_real)q;
            assign_all(&cx, S, nS);
            accumulate(&cx, S, nS, step, Nt, true, &used);
            bool okt[MAXN + 1];
            pde_real rt[MAXN + 1];
            for (int n = 0; n <= MAXN; n++) {
                okt[n] = false;
            }
            okt[Nt] = used >= 3 * NCOL(Nt) && solve_block(&cx, Nt, true, 0, 2, NULL) == 0;
            if (!okt[Nt]) {
                continue;
            }
            residuals(&cx, S, nS, step, Nt, okt, rt);
            if (rt[Nt] < best_rms) {
                best_rms = rt[Nt];
                kappa = cx.kappa;
            }
        }
        if (kappa < PDE_R(0)) {
            kappa = PDE_R(1);
        }
    }
    cx.kappa = kappa;
    assign_all(&cx, S, nS);

    /* the fit of every N from one pass */
    accumulate(&cx, S, nS, 1, nmax, true, &used);
    bool ok[MAXN + 1];
    for (int N = 0; N <= MAXN; N++) {
        ok[N] = false;
        if (N >= p->n_min && N <= nmax && used >= 3 * NCOL(N)) {
            ok[N] = solve_block(&cx, N, true, 0, 2, NULL) == 0;
        }
    }
    pde_real rms[MAXN + 1];
    residuals(&cx, S, nS, 1, nmax, ok, rms);
    pde_real best = PDE_REAL_MAX;
    for (int N = 0; N <= MAXN; N++) {
        if (ok[N] && rms[N] < best) {
            best = rms[N];
        }
    }
    if (best == PDE_REAL_MAX) {
        return PDE_ESINGULAR;
    }
    /* the smallest N fitting the bed within the rule whose margin is within tolerance;
     * failing that, the largest solvable N */
    int N = -1, last = -1;
    for (int n = p->n_min; n <= nmax; n++) {
        if (!ok[n]) {
            continue;
        }
        last = n;
        if (N < 0 && (rms[n] <= (PDE_R(1) + p->rms_rel) * best || rms[n] <= p->rms_abs_mm) &&
            mtrunc[n] <= p->margin_tol_mm) {
            N = n;
        }
    }
    if (N < 0) {
        N = last;
    }
    pde_real cond;
    err = solve_block(&cx, N, true, 0, 2, &cond);
    if (err) {
        return err;
    }

    /* the bed patch, its parameter correction */
    err = pde_bw_plan_init(cx.plan, p->a, N, PDE_BW_POSITIONAL, p->s, p->t);
    if (err) {
        return err;
    }
    pde_real mloc[MAXN + 1][2][3], mc[MAXN + 1][2][3];
    for (int n = 0; n <= N; n++) {
        for (int c = 0; c < 3; c++) {
            mloc[n][0][c] = n == 0 ? cx.marg[0][c] : cx.marg[2 * n - 1][c];
            mloc[n][1][c] = n == 0 ? PDE_R(0) : cx.marg[2 * n][c];
        }
    }
    curve_to_cam(&cx.fr, N, mloc, mc);
    pde_real brc[2][MAXN + 1][2][3], bcc[3], lrc[2][MAXN + 1][2][3], lcc[3];
    err = build_patch(&cx, N, 0, mc, brc, bcc);
    if (!err) {
        err = correct(&cx, S, nS, N, 0, mc, brc, bcc);
    }
    if (err) {
        return err;
    }

    /* the lid at the same N, on a quarter of the fit's sample count (it is smooth; its
     * parameter correction moved the figures by under 3e-5 relative in the tests: not
     * done). Its samples replace the bed's. */
    const long long nquarter = pde_imax(1024, p->fit_points / 4);
    long long nL;
    err = gather(&cx, lid, nlid, nquarter, S, p->fit_points, &nL, NULL);
    if (err) {
        return err;
    }
    assign_all(&cx, S, nL);
    accumulate(&cx, S, nL, 1, N, true, &used);
    if (used < 3 * NCOL(N)) {
        return PDE_EEMPTY;
    }
    err = solve_block(&cx, N, true, 0, 2, NULL);
    if (!err) {
        err = build_patch(&cx, N, 1, mc, lrc, lcc);
    }
    if (err) {
        return err;
    }

    /* figures */
    pde_model_rms_info bi, li;
    err = rms_core(cx.patch[0], bed, nbed, p->rms_points, cx.rms_work, cx.rms_bytes, &bi);
    if (!err) {
        err = rms_core(cx.patch[1], lid, nlid, (int)nquarter, cx.rms_work, cx.rms_bytes, &li);
    }
    if (err) {
        return err;
    }
    pde_real area, bed_area;
    pde_bw_props props;
    const pde_bw_patch *set[2] = {cx.patch[1], cx.patch[0]};
    const int orient[2] = {-1, 1};
    const int nvq = p->quad_nv > 0 ? p->quad_nv : 4 * N + 8;
    err = pde_bw_area(cx.patch[1], p->quad_nq, nvq, &area);
    if (!err) {
        err = pde_bw_properties(set, orient, 2, p->quad_nq, nvq, &props);
    }
    if (err) {
        return err;
    }
    bed_area = props.area - area;
    pde_real solid_mass = PDE_R(0), fold = PDE_R(0);
    if (p->solid_nu != 0) {
        err = pde_model_solid_mass(cx.patch[1], cx.patch[0], p->solid_nu, p->solid_nv,
                                   p->solid_nw, p->density_g_cm3, cx.solid_work,
                                   cx.solid_bytes, &solid_mass, &fold);
        if (err) {
            return err;
        }
    }
    /* all done: write the model */
    pde_memset(model, 0, sizeof *model);
    model->bed = *cx.patch[0];
    model->lid = *cx.patch[1];
    model->N = N;
    model->a = p->a;
    model->s = p->s;
    model->t = p->t;
    model->radial = kappa;
    for (int n = 0; n <= N; n++) {
        for (int h = 0; h < 2; h++) {
            for (int c = 0; c < 3; c++) {
                model->curve[0][n][h][c] = mc[n][h][c];
                model->curve[1][n][h][c] = brc[0][n][h][c];
                model->curve[2][n][h][c] = brc[1][n][h][c];
                model->curve[3][n][h][c] = lrc[0][n][h][c];
                model->curve[4][n][h][c] = lrc[1][n][h][c];
            }
        }
    }
    for (int c = 0; c < 3; c++) {
        model->bed_centre[c] = bcc[c];
        model->lid_centre[c] = lcc[c];
        model->origin[c] = cx.fr.o[c];
        model->e1[c] = cx.fr.e[0][c];
        model->e2[c] = cx.fr.e[1][c];
        model->axis[c] = cx.fr.e[2][c];
    }
    model->ka = cx.ka;
    model->kb = cx.kb;
    model->rms_mm = bi.rms_mm;
    model->max_abs_mm = bi.max_abs_mm;
    model->lid_rms_mm = li.rms_mm;
    model->margin_rms_mm = mtrunc[N];
    for (int n = 0; n <= MAXN; n++) {
        model->fit_rms_mm[n] = rms[n];
        model->margin_trunc_mm[n] = mtrunc[n];
    }
    model->fit_cond = cond;
    model->bed_samples = (int)nbed;
    model->fit_samples = (int)nS;
    model->rms_samples = bi.samples;
    model->outside_samples = (int)outside;
    model->lid_samples = (int)nlid;
    model->centre_used = centre;
    model->area_mm2 = area;
    model->bed_area_mm2 = bed_area;
    model->volume_mm3 = props.volume;
    model->closure = props.closure;
    model->density_g_cm3 = p->density_g_cm3;
    model->mass_g = p->density_g_cm3 * props.volume * PDE_R(1e-3);
    model->solid_mass_g = solid_mass;
    model->solid_fold = fold;
    return 0;
}
