/*
 * The automatic margin: from an aim point, the connected region that lies below a
 * robust skin estimate or differs in reflectance, traced to sub-pixel accuracy by
 * marching squares on a smoothed indicator. Two passes: the skin is first fitted on an
 * annulus of the search window, then refitted on the whole window outside the region
 * the first pass found.
 */
#include "wound_internal.h"

#define MAX_SAMPLES 4096
#define MAX_TERMS 15

const char *pde_wound_auto_reason_str(int reason)
{
    switch (reason) {
    case PDE_WOUND_AUTO_OK: return "margin proposed";
    case PDE_WOUND_AUTO_OUTSIDE: return "aim point is outside the image";
    case PDE_WOUND_AUTO_NOT_ON_SKIN: return "aim point is not on skin";
    case PDE_WOUND_AUTO_NO_REGION: return "no wound region at the aim point";
    case PDE_WOUND_AUTO_OPEN: return "wound region reaches the search window's edge";
    case PDE_WOUND_AUTO_TOO_MANY: return "margin has more vertices than the output holds";
    default: return "unknown reason";
    }
}

typedef struct aparams {
    int h, degree;
    pde_real depth, trace, refl;
} aparams;

static int params_of(const pde_wound_auto_params *p, aparams *a)
{
    if (p == NULL) {
        return PDE_EINVAL;
    }
    a->h = p->window_half_px == 0 ? 160 : p->window_half_px;
    a->degree = p->skin_degree == 0 ? 2 : p->skin_degree;
    a->depth = p->depth_mm > PDE_R(0) ? p->depth_mm : PDE_R(0.3);
    a->refl = p->reflectance_log > PDE_R(0) ? p->reflectance_log : PDE_R(0.2);
    a->trace = p->trace_mm > PDE_R(0) ? p->trace_mm : PDE_R(0.1);
    if (a->h < 8 || a->h > 2048 || a->degree < 1 || a->degree > 4 || !pde_isfinite(a->depth) ||
        !pde_isfinite(a->refl) || !pde_isfinite(a->trace)) {
        return PDE_EINVAL;
    }
    return 0;
}

typedef struct aspace {
    pde_real *ind, *wgt, *sm, *tmp1, *tmp2;
    int *sidx;
    pde_real *sres, *sabs, *sw, *sval;
    int *wind;
} aspace;

static void carve(pde_wound__arena *a, int nw, int ww, aspace *s)
{
    size_t n = (size_t)nw;
    s->ind = pde_wound__take(a, sizeof(pde_real) * n);
    s->wgt = pde_wound__take(a, sizeof(pde_real) * n);
    s->sm = pde_wound__take(a, sizeof(pde_real) * n);
    s->tmp1 = pde_wound__take(a, sizeof(pde_real) * n);
    s->tmp2 = pde_wound__take(a, sizeof(pde_real) * n);
    s->sidx = pde_wound__take(a, sizeof(int) * MAX_SAMPLES);
    s->sres = pde_wound__take(a, sizeof(pde_real) * MAX_SAMPLES);
    s->sabs = pde_wound__take(a, sizeof(pde_real) * MAX_SAMPLES);
    s->sw = pde_wound__take(a, sizeof(pde_real) * MAX_SAMPLES);
    s->sval = pde_wound__take(a, sizeof(pde_real) * MAX_SAMPLES);
    s->wind = pde_wound__take(a, sizeof(int) * (size_t)(ww + 1));
}

int pde_wound_auto_workspace_size(const pde_wound_auto_params *p, size_t *size)
{
    aparams a;
    int err = params_of(p, &a);
    if (err || size == NULL) {
        return err ? err : PDE_EINVAL;
    }
    int side = 2 * a.h + 1;
    pde_wound__arena ar = {NULL, 0, 0};
    aspace s;
    carve(&ar, side * side, side, &s);
    *size = ar.used;
    return 0;
}

/* ---- robust statistics --------------------------------------------------------------- */

/* k-th smallest of v[0..n-1] (reorders v) */
static pde_real select_kth(pde_real *v, int n, int k)
{
    int lo = 0, hi = n - 1;
    while (lo < hi) {
        pde_real piv = v[(lo + hi) / 2];
        int i = lo, j = hi;
        while (i <= j) {
            while (v[i] < piv) i++;
            while (v[j] > piv) j--;
            if (i <= j) {
                pde_real t = v[i];
                v[i] = v[j];
                v[j] = t;
                i++;
                j--;
            }
        }
        if (k <= j) {
            hi = j;
        } else if (k >= i) {
            lo = i;
        } else {
            break;
        }
    }
    return v[k];
}

static int n_terms(int degree)
{
    return (degree + 1) * (degree + 2) / 2;
}

/* 1, a, b, a^2, ab, b^2, a^3, ... */
static void basis(int degree, pde_real a, pde_real b, pde_real *phi)
{
    int k = 0;
    for (int d = 0; d <= degree; d++) {
        for (int e = 0; e <= d; e++) {
            pde_real t = PDE_R(1);
            for (int q = 0; q < d - e; q++) t *= a;
            for (int q = 0; q < e; q++) t *= b;
            phi[k++] = t;
        }
    }
}

/* Tukey-weighted IRLS of val ~ poly(a, b) over the samples; coordinates from the
 * callback. Returns the robust scale (1.4826 MAD) or a negative status. */
typedef void (*coord_fn)(const void *ctx, int idx, pde_real *a, pde_real *b);

static pde_real robust_poly(const void *ctx, coord_fn coords, const int *idx, const pde_real *val,
                            int ns, int degree, pde_real floor_scale, pde_real *beta,
                            pde_real *res, pde_real *wk, pde_real *absr)
{
    int nt = n_terms(degree);
    for (int k = 0; k < ns; k++) {
        wk[k] = PDE_R(1);
    }
    pde_real scale = PDE_R(0);
    for (int it = 0; it < 10; it++) {
        pde_real A[MAX_TERMS * MAX_TERMS], rhs[MAX_TERMS], phi[MAX_TERMS];
        for (int r = 0; r < nt * nt; r++) A[r] = PDE_R(0);
        for (int r = 0; r < nt; r++) rhs[r] = PDE_R(0);
        for (int k = 0; k < ns; k++) {
            if (wk[k] <= PDE_R(0)) {
                continue;
            }
            pde_real a, b;
            coords(ctx, idx[k], &a, &b);
            basis(degree, a, b, phi);
            for (int r = 0; r < nt; r++) {
                pde_real wr = wk[k] * phi[r];
                rhs[r] += wr * val[k];
                for (int c = 0; c <= r; c++) {
                    A[r * nt + c] += wr * phi[c];
                }
            }
        }
        pde_real tr = PDE_R(0);
        for (int r = 0; r < nt; r++) {
            for (int c = r + 1; c < nt; c++) A[r * nt + c] = A[c * nt + r];
            tr += A[r * nt + r];
        }
        for (int r = 0; r < nt; r++) {
            A[r * nt + r] += PDE_R(1e-6) * tr / (pde_real)nt;
        }
        if (pde_wound__cholesky_solve(A, rhs, nt) != 0) {
            return (pde_real)PDE_ESINGULAR;
        }
        for (int r = 0; r < nt; r++) beta[r] = rhs[r];
        for (int k = 0; k < ns; k++) {
            pde_real a, b;
            coords(ctx, idx[k], &a, &b);
            basis(degree, a, b, phi);
            pde_real p = PDE_R(0);
            for (int r = 0; r < nt; r++) p += beta[r] * phi[r];
            res[k] = val[k] - p;
            absr[k] = pde_fabs(res[k]);
        }
        scale = PDE_R(1.4826) * select_kth(absr, ns, ns / 2);
        scale = pde_fmax(scale, floor_scale);
        pde_real c = PDE_R(4.685) * scale;
        for (int k = 0; k < ns; k++) {
            pde_real u = res[k] / c;
            wk[k] = pde_fabs(u) < PDE_R(1) ? (PDE_R(1) - u * u) * (PDE_R(1) - u * u) : PDE_R(0);
        }
    }
    return scale;
}

/* ---- the skin model --------------------------------------------------------------------- */

typedef struct skin {
    const pde_wound_surface *s;
    const pde_cview *white;
    int wx0, wy0, ww, wh;
    pde_real ax, ay, h;
    pde_real c[3], e1[3], e2[3], n[3], rho;
    int degree;
    pde_real beta[MAX_TERMS], gbeta[MAX_TERMS];
    pde_real scale, gscale;
    bool have_white;
    pde_real trefl;   /* the reflectance threshold in use */
} skin;

static void plane_coords(const void *ctx, int idx, pde_real *a, pde_real *b)
{
    const skin *k = ctx;
    int i = k->wx0 + idx % k->ww, j = k->wy0 + idx / k->ww;
    pde_real p[3];
    (void)pde_wound__get(k->s, i, j, p);
    pde_real d[3] = {p[0] - k->c[0], p[1] - k->c[1], p[2] - k->c[2]};
    *a = pde_wound__dot3(d, k->e1) / k->rho;
    *b = pde_wound__dot3(d, k->e2) / k->rho;
}

static void image_coords(const void *ctx, int idx, pde_real *a, pde_real *b)
{
    const skin *k = ctx;
    *a = ((pde_real)(k->wx0 + idx % k->ww) - k->ax) / k->h;
    *b = ((pde_real)(k->wy0 + idx / k->ww) - k->ay) / k->h;
}

static bool white_at(const pde_cview *w, int i, int j, pde_real *l)
{
    pde_real v = w->data[(size_t)j * (size_t)w->stride + (size_t)i];
    if (!(pde_isfinite(v) && v > PDE_R(0))) {
        return false;
    }
    *l = pde_log(v);
    return true;
}

/* Collects the valid window pixels in the annulus [r0, r1] about the aim point that
 * are not excluded (excl != NULL and excl > 0), on every st-th row and column with the
 * smallest st that keeps them within MAX_SAMPLES. Returns their number. */
static int collect(const skin *k, pde_real r0, pde_real r1, const pde_real *excl, int *idx)
{
    for (int st = 1;; st++) {
        int n = 0;
        for (int j = 0; j < k->wh; j += st) {
            for (int i = 0; i < k->ww; i += st) {
                pde_real dx = (pde_real)(k->wx0 + i) - k->ax, dy = (pde_real)(k->wy0 + j) - k->ay;
                pde_real r = pde_sqrt(dx * dx + dy * dy);
                int id = j * k->ww + i;
                pde_real q[3];
                if (r < r0 || r > r1 || (excl != NULL && excl[id] > PDE_R(0)) ||
                    !pde_wound__get(k->s, k->wx0 + i, k->wy0 + j, q)) {
                    continue;
                }
                if (n < MAX_SAMPLES) {
                    idx[n] = id;
                }
                n++;
            }
        }
        if (n <= MAX_SAMPLES) {
            return n;
        }
    }
}

/* Fits the skin to the samples; returns 0 or PDE_EEMPTY (not skin). */
static int fit_skin(skin *k, const int *idx, int ns, aspace *w)
{
    if (ns < 30) {
        return PDE_EEMPTY;
    }
    /* plane by the samples' covariance */
    pde_real mean[3] = {0, 0, 0}, p[3], ref[3];
    (void)pde_wound__get(k->s, k->wx0 + idx[0] % k->ww, k->wy0 + idx[0] / k->ww, ref);
    for (int q = 0; q < ns; q++) {
        (void)pde_wound__get(k->s, k->wx0 + idx[q] % k->ww, k->wy0 + idx[q] / k->ww, p);
        for (int c = 0; c < 3; c++) mean[c] += p[c] - ref[c];
    }
    for (int c = 0; c < 3; c++) mean[c] /= (pde_real)ns;
    pde_real cov[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    for (int q = 0; q < ns; q++) {
        (void)pde_wound__get(k->s, k->wx0 + idx[q] % k->ww, k->wy0 + idx[q] / k->ww, p);
        pde_real d[3] = {p[0] - ref[0] - mean[0], p[1] - ref[1] - mean[1], p[2] - ref[2] - mean[2]};
        for (int r = 0; r < 3; r++) {
            for (int c = 0; c < 3; c++) cov[3 * r + c] += d[r] * d[c];
        }
    }
    pde_real ev[3], V[9];
    pde_wound__sym3_eig(cov, ev, V);
    for (int c = 0; c < 3; c++) {
        k->c[c] = ref[c] + mean[c];
        k->n[c] = V[3 * c];
        k->e1[c] = V[3 * c + 2];
    }
    if (pde_wound__dot3(k->n, k->c) > PDE_R(0)) {
        for (int c = 0; c < 3; c++) k->n[c] = -k->n[c];
    }
    pde_wound__cross3(k->n, k->e1, k->e2);
    k->rho = pde_fmax(pde_sqrt(ev[2] + ev[1]) / pde_sqrt((pde_real)ns) * PDE_R(2), PDE_R(1));
    for (int q = 0; q < ns; q++) {
        (void)pde_wound__get(k->s, k->wx0 + idx[q] % k->ww, k->wy0 + idx[q] / k->ww, p);
        pde_real d[3] = {p[0] - k->c[0], p[1] - k->c[1], p[2] - k->c[2]};
        w->sval[q] = pde_wound__dot3(d, k->n);
    }
    pde_real sc = robust_poly(k, plane_coords, idx, w->sval, ns, k->degree, PDE_R(0.005), k->beta,
                              w->sres, w->sw, w->sabs);
    if (sc < PDE_R(0)) {
        return PDE_EEMPTY;
    }
    k->scale = sc;
    k->have_white = false;
    if (k->white != NULL && k->white->data != NULL) {
        int nv = 0;
        for (int q = 0; q < ns; q++) {
            pde_real l;
            if (white_at(k->white, k->wx0 + idx[q] % k->ww, k->wy0 + idx[q] / k->ww, &l)) {
                w->sidx[nv] = idx[q];
                w->sval[nv] = l;
                nv++;
            }
        }
        if (nv >= 30) {
            pde_real gs = robust_poly(k, image_coords, w->sidx, w->sval, nv, 2, PDE_R(0.002),
                                      k->gbeta, w->sres, w->sw, w->sabs);
            if (gs > PDE_R(0)) {
                k->gscale = gs;
                k->have_white = true;
            }
        }
    }
    return 0;
}

static pde_real poly_eval(const pde_real *beta, int degree, pde_real a, pde_real b)
{
    pde_real phi[MAX_TERMS], v = PDE_R(0);
    basis(degree, a, b, phi);
    for (int r = 0; r < n_terms(degree); r++) v += beta[r] * phi[r];
    return v;
}

/* Indicator per window pixel, max(below / ttrace - 1, |ln r| / trefl - 1), the depth
 * part clamped to [-1, dmax] (dmax reaches the detection level tdetect / ttrace - 1)
 * and the reflectance part to [-1, 1] (a step's zero crossing stays at the step); then
 * its normalised 5x5 binomial smoothing into sm. */
static void indicate(const skin *k, pde_real ttrace, pde_real dmax, pde_real trefl, aspace *w)
{
    for (int j = 0; j < k->wh; j++) {
        for (int i = 0; i < k->ww; i++) {
            int id = j * k->ww + i;
            pde_real v = -PDE_R(2);
            bool have = false;
            pde_real p[3];
            if (pde_wound__get(k->s, k->wx0 + i, k->wy0 + j, p)) {
                pde_real d[3] = {p[0] - k->c[0], p[1] - k->c[1], p[2] - k->c[2]};
                pde_real a = pde_wound__dot3(d, k->e1) / k->rho, b = pde_wound__dot3(d, k->e2) / k->rho;
                pde_real below = poly_eval(k->beta, k->degree, a, b) - pde_wound__dot3(d, k->n);
                v = pde_fmax(-PDE_R(1), pde_fmin(below / ttrace - PDE_R(1), dmax));
                have = true;
            }
            pde_real l;
            if (k->have_white && white_at(k->white, k->wx0 + i, k->wy0 + j, &l)) {
                pde_real a = ((pde_real)(k->wx0 + i) - k->ax) / k->h;
                pde_real b = ((pde_real)(k->wy0 + j) - k->ay) / k->h;
                pde_real r = pde_fabs(l - poly_eval(k->gbeta, 2, a, b)) / trefl - PDE_R(1);
                r = pde_fmax(-PDE_R(1), pde_fmin(r, PDE_R(1)));
                v = have ? pde_fmax(v, r) : r;
                have = true;
            }
            w->wgt[id] = have ? PDE_R(1) : PDE_R(0);
            w->ind[id] = have ? v : PDE_R(0);
        }
    }
    static const pde_real K[5] = {PDE_R(0.0625), PDE_R(0.25), PDE_R(0.375), PDE_R(0.25), PDE_R(0.0625)};
    /* horizontal: tmp1 = K * (ind wgt), tmp2 = K * wgt */
    for (int j = 0; j < k->wh; j++) {
        for (int i = 0; i < k->ww; i++) {
            pde_real a = PDE_R(0), b = PDE_R(0);
            for (int t = -2; t <= 2; t++) {
                int ii = i + t;
                if (ii < 0 || ii >= k->ww) continue;
                int id = j * k->ww + ii;
                a += K[t + 2] * w->ind[id] * w->wgt[id];
                b += K[t + 2] * w->wgt[id];
            }
            w->tmp1[j * k->ww + i] = a;
            w->tmp2[j * k->ww + i] = b;
        }
    }
    for (int j = 0; j < k->wh; j++) {
        for (int i = 0; i < k->ww; i++) {
            pde_real a = PDE_R(0), b = PDE_R(0);
            for (int t = -2; t <= 2; t++) {
                int jj = j + t;
                if (jj < 0 || jj >= k->wh) continue;
                a += K[t + 2] * w->tmp1[jj * k->ww + i];
                b += K[t + 2] * w->tmp2[jj * k->ww + i];
            }
            pde_real v = b > PDE_R(0.05) ? a / b : -PDE_R(1);
            /* no exact zeros: a crossing never falls on a node */
            w->sm[j * k->ww + i] = v == PDE_R(0) ? -PDE_R(1e-6) : v;
        }
    }
}

/* ---- marching squares ------------------------------------------------------------------ */

typedef struct tracer {
    const pde_real *f;
    int ww, wh, x0, y0;
    pde_real ax, ay;       /* aim point, image coordinates */
    pde_real *xy;
    int cap, n;
    int wind;              /* crossings of the ray y = ay, x > ax */
    pde_real px, py, fx, fy;
    bool have_prev;
} tracer;

/* signed crossing of segment (x0, y0)-(x1, y1) with the half-line from the aim point
 * towards +x */
static void tr_wind(tracer *t, pde_real x0, pde_real y0, pde_real x1, pde_real y1)
{
    if ((y0 <= t->ay) != (y1 <= t->ay)) {
        pde_real xc = x0 + (t->ay - y0) / (y1 - y0) * (x1 - x0);
        if (xc > t->ax) {
            t->wind += y1 > y0 ? 1 : -1;
        }
    }
}

static void tr_emit(tracer *t, pde_real x, pde_real y)
{
    if (t->n < t->cap) {
        t->xy[2 * t->n] = x;
        t->xy[2 * t->n + 1] = y;
    }
    if (!t->have_prev) {
        t->fx = x;
        t->fy = y;
        t->have_prev = true;
    } else {
        tr_wind(t, t->px, t->py, x, y);
    }
    t->px = x;
    t->py = y;
    t->n++;
}

static pde_real fval(const tracer *t, int i, int j)
{
    return t->f[j * t->ww + i];
}

/* corner k of cell (ci, cj): 0 (ci,cj) 1 (ci+1,cj) 2 (ci+1,cj+1) 3 (ci,cj+1) */
static void corner(int ci, int cj, int k, int *i, int *j)
{
    *i = ci + (k == 1 || k == 2);
    *j = cj + (k >= 2);
}

static void edge_point(const tracer *t, int ci, int cj, int e, pde_real *x, pde_real *y)
{
    int ia, ja, ib, jb;
    corner(ci, cj, e, &ia, &ja);
    corner(ci, cj, (e + 1) % 4, &ib, &jb);
    pde_real fa = fval(t, ia, ja), fb = fval(t, ib, jb);
    pde_real s = fa / (fa - fb);
    *x = (pde_real)(t->x0 + ia) + s * (pde_real)(ib - ia);
    *y = (pde_real)(t->y0 + ja) + s * (pde_real)(jb - ja);
}

/* Traces the closed zero contour through cell (ci, cj) entered by edge e. Returns 0,
 * or PDE_ERANGE when it leaves the window. */
static int trace(tracer *t, int ci, int cj, int e)
{
    int c0i = ci, c0j = cj, e0 = e;
    t->n = 0;
    t->wind = 0;
    t->have_prev = false;
    long guard = 4L * (long)t->ww * (long)t->wh + 8;
    for (;;) {
        pde_real x, y;
        edge_point(t, ci, cj, e, &x, &y);
        tr_emit(t, x, y);
        bool in[4];
        pde_real sum = PDE_R(0);
        for (int k = 0; k < 4; k++) {
            int i, j;
            corner(ci, cj, k, &i, &j);
            pde_real v = fval(t, i, j);
            in[k] = v > PDE_R(0);
            sum += v;
        }
        int ncross = 0, other = -1;
        for (int k = 0; k < 4; k++) {
            if (in[k] != in[(k + 1) % 4]) {
                ncross++;
                if (k != e) other = k;
            }
        }
        int ex;
        if (ncross == 2) {
            ex = other;
        } else {
            /* saddle: the centre decides which corners the two segments cut off */
            bool cut_outside = sum > PDE_R(0);
            bool a_cut = in[e] != cut_outside;
            ex = a_cut ? (e + 3) % 4 : (e + 1) % 4;
        }
        static const int di[4] = {0, 1, 0, -1}, dj[4] = {-1, 0, 1, 0};
        ci += di[ex];
        cj += dj[ex];
        e = (ex + 2) % 4;
        if (ci < 0 || cj < 0 || ci > t->ww - 2 || cj > t->wh - 2) {
            return PDE_ERANGE;
        }
        if ((ci == c0i && cj == c0j && e == e0) || --guard < 0) {
            break;
        }
    }
    tr_wind(t, t->px, t->py, t->fx, t->fy); /* the closing edge */
    return 0;
}

/* Finds, walking right from node (si, sj), a zero contour that encloses the aim point. */
static int find_contour(tracer *t, int si, int sj)
{
    int i = si;
    for (;;) {
        while (i + 1 < t->ww && !(fval(t, i, sj) > PDE_R(0) && !(fval(t, i + 1, sj) > PDE_R(0)))) {
            i++;
        }
        if (i + 1 >= t->ww) {
            return PDE_ERANGE;
        }
        /* the crossing is on the edge (i, sj)-(i+1, sj): top edge of the cell below, or
         * bottom edge of the cell above on the window's last row */
        int err = sj + 1 < t->wh ? trace(t, i, sj, 0) : trace(t, i, sj - 1, 2);
        if (err) {
            return err;
        }
        if (t->wind != 0) {
            return 0;
        }
        i++;
    }
}

/* The region inside the contour holds at least 4 pixels at the detection level: below
 * the skin by tdetect (raw depth indicator >= dlev) or of other reflectance. */
static bool detected(const skin *k, aspace *w, const pde_real *xy, int n, pde_real dlev)
{
    int hits = 0;
    for (int j = 0; j < k->wh && hits < 4; j++) {
        pde_wound__wind_row(xy, n, (pde_real)k->wx0, (pde_real)(k->wy0 + j), k->ww, w->wind);
        for (int i = 0; i < k->ww; i++) {
            if (w->wind[i] == 0 || w->wgt[j * k->ww + i] <= PDE_R(0)) {
                continue;
            }
            pde_real v = w->ind[j * k->ww + i];
            pde_real l;
            bool refl = false;
            if (k->have_white && white_at(k->white, k->wx0 + i, k->wy0 + j, &l)) {
                pde_real a = ((pde_real)(k->wx0 + i) - k->ax) / k->h;
                pde_real b = ((pde_real)(k->wy0 + j) - k->ay) / k->h;
                refl = pde_fabs(l - poly_eval(k->gbeta, 2, a, b)) > k->trefl;
            }
            if (v >= dlev * (PDE_R(1) - PDE_R(1e-6)) || refl) {
                hits++;
            }
        }
    }
    return hits >= 4;
}

/* ---- the proposal ------------------------------------------------------------------------ */

static int give(pde_wound_auto_info *info, int reason, int code)
{
    if (info != NULL) {
        info->reason = reason;
    }
    return code;
}

int pde_wound_auto_margin(const pde_wound_surface *surf, const pde_cview *white,
                          const pde_wound_auto_params *p, pde_real *xy, int cap, int *n_out,
                          pde_wound_auto_info *info, void *work, size_t work_size)
{
    aparams A;
    int err = params_of(p, &A);
    if (err || xy == NULL || n_out == NULL || cap < 3 || pde_wound__surface_check(surf) != 0) {
        return err ? err : PDE_EINVAL;
    }
    if (white != NULL && white->data != NULL &&
        (white->width != surf->width || white->height != surf->height || white->stride < white->width)) {
        return PDE_EINVAL;
    }
    size_t need = 0;
    (void)pde_wound_auto_workspace_size(p, &need);
    if (work == NULL || work_size < need) {
        return PDE_ENOSPC;
    }
    if (info != NULL) {
        pde_memset(info, 0, sizeof(*info));
    }
    if (!pde_isfinite(p->aim_x) || !pde_isfinite(p->aim_y) || p->aim_x < PDE_R(0) ||
        p->aim_y < PDE_R(0) || p->aim_x > (pde_real)(surf->width - 1) ||
        p->aim_y > (pde_real)(surf->height - 1)) {
        return give(info, PDE_WOUND_AUTO_OUTSIDE, PDE_ERANGE);
    }
    skin k;
    pde_memset(&k, 0, sizeof(k));
    k.s = surf;
    k.white = white;
    k.ax = p->aim_x;
    k.ay = p->aim_y;
    k.h = (pde_real)A.h;
    k.degree = A.degree;
    int ai = (int)pde_round(p->aim_x), aj = (int)pde_round(p->aim_y);
    k.wx0 = pde_imax(0, ai - A.h);
    k.wy0 = pde_imax(0, aj - A.h);
    k.ww = pde_imin(surf->width - 1, ai + A.h) - k.wx0 + 1;
    k.wh = pde_imin(surf->height - 1, aj + A.h) - k.wy0 + 1;
    if (k.ww < 8 || k.wh < 8) {
        return give(info, PDE_WOUND_AUTO_OUTSIDE, PDE_ERANGE);
    }
    pde_wound__arena ar = {work, 0, work_size};
    aspace w;
    carve(&ar, k.ww * k.wh, k.ww, &w);

    /* something valid at the aim point */
    int valid_near = 0;
    for (int j = pde_imax(0, aj - 4); j <= pde_imin(surf->height - 1, aj + 4); j++) {
        for (int i = pde_imax(0, ai - 4); i <= pde_imin(surf->width - 1, ai + 4); i++) {
            pde_real q[3];
            valid_near += pde_wound__get(surf, i, j, q) ? 1 : 0;
        }
    }
    if (valid_near == 0) {
        return give(info, PDE_WOUND_AUTO_NOT_ON_SKIN, PDE_EEMPTY);
    }

    tracer t;
    pde_memset(&t, 0, sizeof(t));
    t.f = w.sm;
    t.ww = k.ww;
    t.wh = k.wh;
    t.x0 = k.wx0;
    t.y0 = k.wy0;
    t.ax = p->aim_x;
    t.ay = p->aim_y;
    t.xy = xy;
    t.cap = cap;
    pde_real tdetect = A.depth, ttrace = A.trace, trefl = A.refl;
    int ns = 0;
    for (int pass = 0; pass < 2; pass++) {
        if (pass == 0) {
            ns = collect(&k, PDE_R(0.5) * k.h, k.h, NULL, w.sidx);
        } else {
            /* refit outside the first region (its inside and where the indicator is near
             * the threshold): exclusion marks in tmp1 */
            for (int q = 0; q < k.ww * k.wh; q++) {
                w.tmp1[q] = w.sm[q] > -PDE_R(0.5) ? PDE_R(1) : PDE_R(0);
            }
            if (t.n <= cap) {
                for (int j = 0; j < k.wh; j++) {
                    pde_wound__wind_row(xy, t.n, (pde_real)k.wx0, (pde_real)(k.wy0 + j), k.ww, w.wind);
                    for (int i = 0; i < k.ww; i++) {
                        if (w.wind[i] != 0) w.tmp1[j * k.ww + i] = PDE_R(1);
                    }
                }
            }
            ns = collect(&k, PDE_R(0), PDE_R(2) * k.h, w.tmp1, w.sidx);
        }
        err = fit_skin(&k, w.sidx, ns, &w);
        if (err) {
            return give(info, PDE_WOUND_AUTO_NOT_ON_SKIN, PDE_EEMPTY);
        }
        if (k.scale > PDE_R(1.5)) {
            return give(info, PDE_WOUND_AUTO_NOT_ON_SKIN, PDE_EEMPTY);
        }
        tdetect = pde_fmax(A.depth, PDE_R(5) * k.scale);
        ttrace = pde_fmin(tdetect, pde_fmax(A.trace, PDE_R(3) * k.scale));
        trefl = pde_fmax(A.refl, k.have_white ? PDE_R(5) * k.gscale : PDE_R(0));
        k.trefl = trefl;
        indicate(&k, ttrace, pde_fmax(PDE_R(1), tdetect / ttrace - PDE_R(1)), trefl, &w);
        /* start from the strongest node near the aim point */
        int si = -1, sj = -1;
        pde_real best = PDE_R(0);
        for (int j = aj - 2; j <= aj + 2; j++) {
            for (int i = ai - 2; i <= ai + 2; i++) {
                int li = i - k.wx0, lj = j - k.wy0;
                if (li < 0 || lj < 0 || li >= k.ww || lj >= k.wh) continue;
                pde_real v = w.sm[lj * k.ww + li];
                if (v > best) {
                    best = v;
                    si = li;
                    sj = lj;
                }
            }
        }
        if (si < 0) {
            return give(info, PDE_WOUND_AUTO_NO_REGION, PDE_EDEGEN);
        }
        err = find_contour(&t, si, sj);
        if (err) {
            return give(info, PDE_WOUND_AUTO_OPEN, PDE_ERANGE);
        }
        if (t.n <= cap && !detected(&k, &w, xy, t.n, tdetect / ttrace - PDE_R(1))) {
            return give(info, PDE_WOUND_AUTO_NO_REGION, PDE_EDEGEN);
        }
    }
    if (info != NULL) {
        info->skin_scale_mm = k.scale;
        info->reflectance_scale = k.have_white ? k.gscale : PDE_R(0);
        info->depth_threshold_mm = tdetect;
        info->trace_depth_mm = ttrace;
        info->reflectance_threshold = k.have_white ? trefl : PDE_R(0);
        info->skin_samples = ns;
    }
    *n_out = t.n;
    if (t.n > cap) {
        return give(info, PDE_WOUND_AUTO_TOO_MANY, PDE_ENOSPC);
    }
    if (t.n < 3) {
        return give(info, PDE_WOUND_AUTO_NO_REGION, PDE_EDEGEN);
    }
    return give(info, PDE_WOUND_AUTO_OK, 0);
}
