/*
 * pdecore/forecast: the margin's curvature-dependent advance fitted to a series of
 * visits, and the forecast from it (pdecore/forecast.h).
 */
#include "pdecore/forecast.h"
#include "pdecore/linalg.h"
#include "pdecore/pdmath.h"

#define DEF_HARMONICS 3
#define DEF_ITERATIONS 6
#define DEF_MAX_STEP PDE_R(0.25)
#define RIDGE PDE_R(0.002)
#define FLOOR_FRACTION PDE_R(0.01)
#define MAX_STEPS 200000

/* two-sided 95% Student t quantile for dof >= 1 degrees of freedom */
static pde_real t95(int dof)
{
    static const float t[30] = {12.706f, 4.303f, 3.182f, 2.776f, 2.571f, 2.447f, 2.365f, 2.306f,
                                2.262f, 2.228f, 2.201f, 2.179f, 2.160f, 2.145f, 2.131f, 2.120f,
                                2.110f, 2.101f, 2.093f, 2.086f, 2.080f, 2.074f, 2.069f, 2.064f,
                                2.060f, 2.056f, 2.052f, 2.048f, 2.045f, 2.042f};
    if (dof < 1) {
        dof = 1;
    }
    return dof <= 30 ? (pde_real)t[dof - 1] : PDE_R(1.96) + PDE_R(2.4) / (pde_real)dof;
}
#define MAX_HORIZON_DAYS PDE_R(3650)

typedef struct cfg {
    int m, h, b, np, smooth, iterations;
    pde_real max_step;
} cfg;

static int get_cfg(int samples, const pde_forecast_params *pp, cfg *c)
{
    pde_forecast_params d = {0, 0, 0, PDE_R(0)};
    if (pp == NULL) {
        pp = &d;
    }
    if (samples < PDE_FORECAST_MIN_SAMPLES || samples > PDE_FORECAST_MAX_SAMPLES ||
        samples % 2 != 0) {
        return PDE_EINVAL;
    }
    c->m = samples;
    c->h = pp->harmonics == 0 ? DEF_HARMONICS : pp->harmonics;
    if (c->h < 1 || c->h > PDE_FORECAST_MAX_HARMONICS) {
        return PDE_EINVAL;
    }
    c->b = 2 * c->h + 1;
    c->np = 2 + c->b;
    c->smooth = pp->smooth_harmonics == 0 ? pde_imin(10, samples / 4) : pp->smooth_harmonics;
    if (c->smooth < 2 || c->smooth > samples / 2 - 1) {
        return PDE_EINVAL;
    }
    c->iterations = pp->iterations == 0 ? DEF_ITERATIONS : pp->iterations < 0 ? 0 : pp->iterations;
    if (c->iterations > 50) {
        return PDE_EINVAL;
    }
    c->max_step = pp->max_step_days == PDE_R(0) ? DEF_MAX_STEP : pp->max_step_days;
    if (!(c->max_step > PDE_R(0) && c->max_step <= PDE_R(30))) {
        return PDE_EINVAL;
    }
    return 0;
}

/* ---- the workspace -------------------------------------------------------------------- */

typedef struct layout {
    size_t sm, basis, buf, pred, a, rhs, res0, res1, dft, ls, total;
    int rows;
} layout;

static size_t reals(size_t n)
{
    return pde_align_up(n * sizeof(pde_real));
}

static int get_layout(int n, const cfg *c, layout *l)
{
    if (n < 1 || n > PDE_FORECAST_MAX_VISITS) {
        return PDE_EINVAL;
    }
    size_t m = (size_t)c->m, pairs = (size_t)(n > 1 ? n - 1 : 1);
    l->rows = (int)(pairs * m) + 2;
    size_t ls = pde_linalg_lstsq_workspace_size(l->rows, c->np, 1);
    if (ls == 0) {
        return PDE_EINVAL;
    }
    size_t o = 0;
    l->sm = o;
    o += reals((size_t)n * m);
    l->basis = o;
    o += reals(m * (size_t)c->b);
    l->buf = o;
    o += reals(4 * m);
    l->pred = o;
    o += reals(2 * m);
    l->a = o;
    o += reals((size_t)l->rows * (size_t)c->np);
    l->rhs = o;
    o += reals((size_t)l->rows);
    l->res0 = o;
    o += reals(pairs * m);
    l->res1 = o;
    o += reals(pairs * m);
    l->dft = o;
    o += reals(m + 2);
    l->ls = o;
    o += ls;
    l->total = o;
    return 0;
}

size_t pde_forecast_workspace_size(int n, int samples, const pde_forecast_params *params)
{
    cfg c;
    layout l;
    if (get_cfg(samples, params, &c) != 0 || get_layout(n, &c, &l) != 0) {
        return 0;
    }
    return l.total;
}

#define AT(T, base, off) ((T *)(void *)((unsigned char *)(base) + (off)))

/* ---- shapes --------------------------------------------------------------------------- */

static pde_real angle(int k, int m)
{
    return PDE_TWO_PI * (pde_real)(k % m) / (pde_real)m;
}

static void make_basis(const cfg *c, pde_real *basis)
{
    for (int j = 0; j < c->m; j++) {
        pde_real *row = basis + (size_t)j * (size_t)c->b;
        row[0] = PDE_R(1);
        for (int h = 1; h <= c->h; h++) {
            pde_real s, co;
            pde_sincos(angle(h * j, c->m), &s, &co);
            row[2 * h - 1] = co;
            row[2 * h] = s;
        }
    }
}

/* keeps harmonics 0..c->smooth of r (M) into out (may be r); dft: M + 2 reals */
static void smooth(const cfg *c, const pde_real *r, pde_real *out, pde_real *dft)
{
    int m = c->m, s = c->smooth;
    for (int k = 0; k <= s; k++) {
        pde_real a = PDE_R(0), b = PDE_R(0);
        for (int j = 0; j < m; j++) {
            pde_real sn, cs;
            pde_sincos(angle(k * j, m), &sn, &cs);
            a += r[j] * cs;
            b += r[j] * sn;
        }
        pde_real sc = (k == 0 ? PDE_R(1) : PDE_R(2)) / (pde_real)m;
        dft[2 * k] = a * sc;
        dft[2 * k + 1] = b * sc;
    }
    for (int j = 0; j < m; j++) {
        pde_real v = dft[0];
        for (int k = 1; k <= s; k++) {
            pde_real sn, cs;
            pde_sincos(angle(k * j, m), &sn, &cs);
            v += dft[2 * k] * cs + dft[2 * k + 1] * sn;
        }
        out[j] = v;
    }
}

pde_real pde_forecast_polar_area(const pde_real *r, int samples)
{
    if (r == NULL || samples < 3) {
        return PDE_R(0);
    }
    pde_real s = PDE_R(0);
    for (int j = 0; j < samples; j++) {
        s += r[j] * r[(j + 1) % samples];
    }
    return PDE_R(0.5) * s * pde_sin(PDE_TWO_PI / (pde_real)samples);
}

/* the local geometry at sample j: L / r and the curvature */
static void geometry(const pde_real *r, int m, int j, pde_real *l_over_r, pde_real *kappa)
{
    pde_real hh = PDE_TWO_PI / (pde_real)m;
    pde_real rm = r[(j + m - 1) % m], rp = r[(j + 1) % m], rj = r[j];
    pde_real rt = (rp - rm) / (PDE_R(2) * hh), rtt = (rp - PDE_R(2) * rj + rm) / (hh * hh);
    pde_real L = pde_sqrt(rj * rj + rt * rt);
    *l_over_r = L / rj;
    *kappa = (rj * rj + PDE_R(2) * rt * rt - rj * rtt) / (L * L * L);
}

static void rhs(const cfg *c, const pde_real *basis, const pde_real *p, const pde_real *r,
                pde_real *out)
{
    pde_real beta = pde_fmax(p[1], PDE_R(0));
    for (int j = 0; j < c->m; j++) {
        pde_real lr, kap, w = PDE_R(0);
        geometry(r, c->m, j, &lr, &kap);
        const pde_real *row = basis + (size_t)j * (size_t)c->b;
        for (int k = 0; k < c->b; k++) {
            w += p[2 + k] * row[k];
        }
        out[j] = -p[0] * r[j] - lr * (w + beta * kap);
    }
}

/* the explicit scheme's step limit at shape r */
static pde_real stable_step(const cfg *c, const pde_real *basis, const pde_real *p,
                            const pde_real *r)
{
    pde_real rmin = r[0], rmax = r[0], wmax = PDE_R(0);
    for (int j = 0; j < c->m; j++) {
        rmin = pde_fmin(rmin, r[j]);
        rmax = pde_fmax(rmax, r[j]);
        pde_real w = PDE_R(0);
        const pde_real *row = basis + (size_t)j * (size_t)c->b;
        for (int k = 0; k < c->b; k++) {
            w += p[2 + k] * row[k];
        }
        wmax = pde_fmax(wmax, pde_fabs(w));
    }
    pde_real hh = PDE_TWO_PI / (pde_real)c->m, dt = c->max_step;
    pde_real beta = pde_fmax(p[1], PDE_R(0));
    if (beta > PDE_R(0)) {
        dt = pde_fmin(dt, PDE_R(0.4) * hh * hh * rmin * rmin / beta);
    }
    pde_real adv = wmax + pde_fabs(p[0]) * rmax;
    if (adv > PDE_R(0)) {
        dt = pde_fmin(dt, PDE_R(0.5) * hh * rmin / adv);
    }
    return dt;
}

/* r1 = r0 evolved over dt (r1 may be r0); buf: 4 M reals. hfix > 0: equal steps of at
 * most hfix (the fit's residuals: a step that moved with the parameters would make the
 * residuals jump under the numerical Jacobian's tiny changes); else each step at the
 * stability limit of the shape it starts from. */
static int evolve_h(const cfg *c, const pde_real *basis, const pde_real *p, const pde_real *r0,
                    pde_real dt, pde_real hfix, pde_real *r1, pde_real *buf)
{
    int m = c->m;
    pde_real *y = buf, *k1 = buf + m, *k2 = buf + 2 * m, *yt = buf + 3 * m;
    pde_real mean = PDE_R(0);
    for (int j = 0; j < m; j++) {
        y[j] = r0[j];
        mean += r0[j];
    }
    pde_real floor_r = FLOOR_FRACTION * mean / (pde_real)m;
    pde_real t = PDE_R(0), hf = PDE_R(0);
    int steps = 0;
    if (hfix > PDE_R(0)) {
        pde_real k = pde_floor(dt / hfix) + PDE_R(1);
        if (!(k <= (pde_real)MAX_STEPS)) {
            return PDE_ECONV;
        }
        hf = dt / k;
    }
    while (t < dt) {
        if (++steps > MAX_STEPS) {
            return PDE_ECONV;
        }
        pde_real h = pde_fmin(hf > PDE_R(0) ? hf : stable_step(c, basis, p, y), dt - t);
        if (!(h > PDE_R(0))) {
            return PDE_ECONV;
        }
        if (dt - t - h < PDE_R(1e-6) * dt) {
            h = dt - t;
        }
        rhs(c, basis, p, y, k1);
        for (int j = 0; j < m; j++) {
            yt[j] = pde_fmax(y[j] + h * k1[j], floor_r);
        }
        rhs(c, basis, p, yt, k2);
        for (int j = 0; j < m; j++) {
            pde_real v = y[j] + PDE_R(0.5) * h * (k1[j] + k2[j]);
            if (!pde_isfinite(v)) {
                return PDE_ECONV;
            }
            y[j] = pde_fmax(v, floor_r);
        }
        t += h;
    }
    for (int j = 0; j < m; j++) {
        r1[j] = y[j];
    }
    return 0;
}

static int evolve(const cfg *c, const pde_real *basis, const pde_real *p, const pde_real *r0,
                  pde_real dt, pde_real *r1, pde_real *buf)
{
    return evolve_h(c, basis, p, r0, dt, PDE_R(0), r1, buf);
}

int pde_forecast_evolve(const pde_real *r0, int samples, int harmonics, const pde_real *p,
                        pde_real dt, pde_real max_step_days, pde_real *r1, void *work,
                        size_t work_bytes)
{
    pde_forecast_params pp = {harmonics, 0, 0, max_step_days};
    cfg c;
    layout l;
    if (r0 == NULL || p == NULL || r1 == NULL || get_cfg(samples, &pp, &c) != 0 ||
        get_layout(1, &c, &l) != 0 || !(dt >= PDE_R(0)) || !pde_isfinite(dt)) {
        return PDE_EINVAL;
    }
    if (work == NULL || work_bytes < l.total) {
        return PDE_ENOSPC;
    }
    for (int k = 0; k < c.np; k++) {
        if (!pde_isfinite(p[k])) {
            return PDE_EINVAL;
        }
    }
    for (int j = 0; j < samples; j++) {
        if (!(r0[j] > PDE_R(0)) || !pde_isfinite(r0[j])) {
            return PDE_EINVAL;
        }
    }
    pde_real *basis = AT(pde_real, work, l.basis);
    make_basis(&c, basis);
    return evolve(&c, basis, p, r0, dt, r1, AT(pde_real, work, l.buf));
}

/* ---- the fit ----------------------------------------------------------------------------- */

typedef struct ctx {
    const cfg *c;
    const layout *l;
    const pde_forecast_series *s;
    void *work;
    pde_real *sm, *basis, *buf, *pred;
    pde_real hfix;            /* the residuals' fixed step, 0: adaptive */
} ctx;

/* the one-visit-ahead residuals of p (pairs x M into res), their sum of squares */
static int residuals(const ctx *x, const pde_real *p, pde_real *res, pde_real *rss)
{
    int m = x->c->m, q = 0;
    pde_real s2 = PDE_R(0);
    for (int i = 0; i + 1 < x->s->n; i++) {
        pde_real dt = x->s->day[i + 1] - x->s->day[i];
        if (!(dt > PDE_R(0))) {
            continue;
        }
        int e = evolve_h(x->c, x->basis, p, x->sm + (size_t)i * (size_t)m, dt, x->hfix,
                         x->pred, x->buf);
        if (e != 0) {
            return e;
        }
        const pde_real *obs = x->sm + (size_t)(i + 1) * (size_t)m;
        for (int j = 0; j < m; j++) {
            pde_real d = x->pred[j] - obs[j];
            res[(size_t)q * (size_t)m + (size_t)j] = d;
            s2 += d * d;
        }
        q++;
    }
    *rss = s2;
    return 0;
}

/* Appends the ridge rows below the rows x np system a, b: RIDGE x the column norms of c
 * and beta, pulling p + x (p NULL: x) towards 0. */
static void append_ridge(const cfg *c, pde_real *a, pde_real *b, int rows, const pde_real *p)
{
    for (int k = 0; k < 2; k++) {
        pde_real sq = PDE_R(0);
        for (int i = 0; i < rows; i++) {
            pde_real v = a[(size_t)i * (size_t)c->np + (size_t)k];
            sq += v * v;
        }
        pde_real lam = RIDGE * pde_sqrt(sq);
        if (!(lam > PDE_R(0))) {
            lam = PDE_R(1e-6);
        }
        pde_real *row = a + (size_t)(rows + k) * (size_t)c->np;
        for (int t = 0; t < c->np; t++) {
            row[t] = t == k ? lam : PDE_R(0);
        }
        b[rows + k] = p != NULL ? -lam * p[k] : PDE_R(0);
    }
}

static int collocation(const ctx *x, int pairs, pde_real *p)
{
    const cfg *c = x->c;
    int m = c->m, np = c->np, q = 0;
    pde_real *a = AT(pde_real, x->work, x->l->a), *b = AT(pde_real, x->work, x->l->rhs);
    pde_real *mid = x->pred;
    for (int i = 0; i + 1 < x->s->n; i++) {
        pde_real dt = x->s->day[i + 1] - x->s->day[i];
        if (!(dt > PDE_R(0))) {
            continue;
        }
        const pde_real *r0 = x->sm + (size_t)i * (size_t)m, *r1 = r0 + m;
        for (int j = 0; j < m; j++) {
            mid[j] = PDE_R(0.5) * (r0[j] + r1[j]);
        }
        for (int j = 0; j < m; j++) {
            pde_real lr, kap;
            geometry(mid, m, j, &lr, &kap);
            pde_real *row = a + ((size_t)q * (size_t)m + (size_t)j) * (size_t)np;
            const pde_real *bs = x->basis + (size_t)j * (size_t)c->b;
            row[0] = -dt * mid[j];
            row[1] = -dt * lr * kap;
            for (int k = 0; k < c->b; k++) {
                row[2 + k] = -dt * lr * bs[k];
            }
            b[(size_t)q * (size_t)m + (size_t)j] = r1[j] - r0[j];
        }
        q++;
    }
    int rows = pairs * m;
    append_ridge(c, a, b, rows, NULL);
    int e = pde_linalg_lstsq(rows + 2, np, a, np, b, 1, 1, p, 1, NULL,
                             AT(void, x->work, x->l->ls), x->l->total - x->l->ls);
    if (e == 0) {
        p[1] = pde_fmax(p[1], PDE_R(0));
    }
    return e;
}

static pde_real fd_step(int k, pde_real v)
{
#if PDE_REAL_IS_FLOAT
    pde_real rel = PDE_R(3e-3);
#else
    pde_real rel = PDE_R(1e-6);
#endif
    pde_real typical = k == 0 ? PDE_R(0.01) : PDE_R(0.05);
    return rel * (pde_fabs(v) + typical);
}

/* Gauss-Newton on the one-visit-ahead residuals; *steps taken */
static int refine(ctx *x, int pairs, pde_real *p, pde_real *rss_out, int *steps)
{
    const cfg *c = x->c;
    /* half the stability limit of the start's parameters on every visit's shape */
    pde_real hfix = c->max_step;
    for (int i = 0; i < x->s->n; i++) {
        hfix = pde_fmin(hfix, PDE_R(0.5) * stable_step(c, x->basis, p, x->sm + (size_t)i * (size_t)c->m));
    }
    x->hfix = hfix;
    int m = c->m, np = c->np, rows = pairs * m;
    pde_real *a = AT(pde_real, x->work, x->l->a), *b = AT(pde_real, x->work, x->l->rhs);
    pde_real *r0 = AT(pde_real, x->work, x->l->res0), *r1 = AT(pde_real, x->work, x->l->res1);
    pde_real rss, rss1, pt[PDE_FORECAST_MAX_PARAMS], dp[PDE_FORECAST_MAX_PARAMS];
    int e = residuals(x, p, r0, &rss);
    *steps = 0;
    for (int it = 0; e == 0 && it < c->iterations; it++) {
        for (int k = 0; k < np; k++) {
            for (int t = 0; t < np; t++) {
                pt[t] = p[t];
            }
            pde_real h = fd_step(k, p[k]);
            pt[k] += h;
            e = residuals(x, pt, r1, &rss1);
            if (e != 0) {
                return e;
            }
            for (int i = 0; i < rows; i++) {
                a[(size_t)i * (size_t)np + (size_t)k] = (r1[i] - r0[i]) / h;
            }
        }
        for (int i = 0; i < rows; i++) {
            b[i] = -r0[i];
        }
        append_ridge(c, a, b, rows, p);
        e = pde_linalg_lstsq(rows + 2, np, a, np, b, 1, 1, dp, 1, NULL,
                             AT(void, x->work, x->l->ls), x->l->total - x->l->ls);
        if (e != 0) {
            return e;
        }
        bool better = false;
        pde_real step = PDE_R(1);
        for (int half = 0; half < 5 && !better; half++, step *= PDE_R(0.5)) {
            for (int t = 0; t < np; t++) {
                pt[t] = p[t] + step * dp[t];
            }
            pt[1] = pde_fmax(pt[1], PDE_R(0));
            /* a step that blows the integration up is a step too long */
            if (residuals(x, pt, r1, &rss1) == 0 && rss1 < rss) {
                better = true;
            }
        }
        if (!better) {
            break;
        }
        pde_real gain = rss - rss1;
        for (int t = 0; t < np; t++) {
            p[t] = pt[t];
        }
        e = residuals(x, p, r0, &rss);
        (*steps)++;
        if (gain <= PDE_R(1e-6) * rss) {
            break;
        }
    }
    *rss_out = rss;
    x->hfix = PDE_R(0);
    return e;
}

static int check_series(const pde_forecast_series *s, int *distinct)
{
    if (s == NULL || s->day == NULL || s->r == NULL) {
        return PDE_EINVAL;
    }
    if (s->n < 1 || s->n > PDE_FORECAST_MAX_VISITS) {
        return PDE_EINVAL;
    }
    int d = 0;
    for (int i = 0; i < s->n; i++) {
        if (!pde_isfinite(s->day[i])) {
            return PDE_EDOM;
        }
        if (i > 0 && s->day[i] < s->day[i - 1]) {
            return PDE_EORDER;
        }
        d += i == 0 || s->day[i] > s->day[i - 1];
        for (int j = 0; j < s->samples; j++) {
            pde_real v = s->r[(size_t)i * (size_t)s->samples + (size_t)j];
            if (!pde_isfinite(v) || !(v > PDE_R(0))) {
                return PDE_EDOM;
            }
        }
    }
    *distinct = d;
    return 0;
}

static bool known(const pde_real *a, int i)
{
    return a != NULL && pde_isfinite(a[i]) && a[i] > PDE_R(0);
}

static pde_real mean_radius(const pde_real *r, int m)
{
    return pde_sqrt(pde_forecast_polar_area(r, m) / PDE_PI);
}

/* depth ~ R^gamma over the visits; shape factor ln(V / (A d)) */
static void fit_depth(const ctx *x, pde_forecast_fit *f)
{
    const pde_forecast_series *s = x->s;
    int m = x->c->m, k = 0;
    pde_real sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
    for (int i = 0; i < s->n; i++) {
        if (!known(s->depth, i)) {
            continue;
        }
        pde_real lx = pde_log(mean_radius(x->sm + (size_t)i * (size_t)m, m));
        pde_real ly = pde_log(s->depth[i]);
        sx += lx;
        sy += ly;
        sxx += lx * lx;
        sxy += lx * ly;
        syy += ly * ly;
        k++;
    }
    f->depth_gamma = PDE_R(1);
    f->depth_log_sd = PDE_R(0);
    if (k >= 2) {
        pde_real kk = (pde_real)k, vx = sxx - sx * sx / kk, cxy = sxy - sx * sy / kk;
        pde_real vy = syy - sy * sy / kk;
        if (vx > PDE_R(4e-4) * kk) {
            pde_real g = cxy / vx;
            f->depth_gamma = pde_fmin(pde_fmax(g, PDE_R(0)), PDE_R(3));
            if (k > 2) {
                pde_real g2 = f->depth_gamma;
                pde_real rss = vy - PDE_R(2) * g2 * cxy + g2 * g2 * vx;
                f->depth_log_sd = pde_sqrt(pde_fmax(rss, PDE_R(0)) / (kk - PDE_R(2)));
            }
        } else if (k > 1) {
            f->depth_log_sd = pde_sqrt(pde_fmax(vy, PDE_R(0)) / (kk - PDE_R(1)));
        }
    }
    pde_real ss = 0, ss2 = 0;
    int q = 0;
    for (int i = 0; i < s->n; i++) {
        if (!known(s->depth, i) || !known(s->volume, i)) {
            continue;
        }
        pde_real a = known(s->area, i) ? s->area[i]
                                       : pde_forecast_polar_area(x->sm + (size_t)i * (size_t)m, m);
        pde_real v = pde_log(s->volume[i] / (a * s->depth[i]));
        ss += v;
        ss2 += v * v;
        q++;
    }
    f->shape_log_sd = q > 1 ? pde_sqrt(pde_fmax(ss2 - ss * ss / (pde_real)q, PDE_R(0)) /
                                       (pde_real)(q - 1))
                            : PDE_R(0);
}

/* the error of p's forecast from visit i to the next (dt > 0): its radius RMS per day
 * (*q), ln(area) ratio per day (*la) and sum of squares (*s2) */
static int pair_error(const ctx *x, const pde_real *p, int i, pde_real *q, pde_real *la,
                      pde_real *s2)
{
    int m = x->c->m;
    pde_real dt = x->s->day[i + 1] - x->s->day[i];
    int e = evolve(x->c, x->basis, p, x->sm + (size_t)i * (size_t)m, dt, x->pred, x->buf);
    if (e != 0) {
        return e;
    }
    const pde_real *obs = x->sm + (size_t)(i + 1) * (size_t)m;
    pde_real ss = 0;
    for (int j = 0; j < m; j++) {
        pde_real d = x->pred[j] - obs[j];
        ss += d * d;
    }
    *s2 = ss;
    *q = pde_sqrt(ss / (pde_real)m) / dt;
    *la = pde_log(pde_forecast_polar_area(x->pred, m) / pde_forecast_polar_area(obs, m)) / dt;
    return 0;
}

/* The band's rates: the in-sample one-visit-ahead errors of p (times sqrt(pairs /
 * (pairs - 1))), pooled with the out-of-sample ones of the collocation fit of every
 * prefix of at least PDE_FORECAST_MIN_VISITS days forecasting its next visit. */
static int band_rates(ctx *x, const pde_real *p, int pairs, pde_forecast_fit *f)
{
    const pde_forecast_series *s = x->s;
    pde_real sr = 0, sa = 0, s2 = 0, q, la, ss;
    for (int i = 0; i + 1 < s->n; i++) {
        if (!(s->day[i + 1] > s->day[i])) {
            continue;
        }
        int e = pair_error(x, p, i, &q, &la, &ss);
        if (e != 0) {
            return e;
        }
        s2 += ss;
        sr += q * q;
        sa += la * la;
    }
    pde_real pp = (pde_real)pairs, infl2 = pp / (pp - PDE_R(1));
    f->rms_mm = pde_sqrt(s2 / (pp * (pde_real)x->c->m));
    sr *= infl2;
    sa *= infl2;
    int outs = 0, days = 1;
    pde_real so = 0, sao = 0;
    pde_forecast_series prefix = *s;
    x->s = &prefix;
    for (int i = 1; i + 1 < s->n; i++) {
        days += s->day[i] > s->day[i - 1];
        if (days < PDE_FORECAST_MIN_VISITS || !(s->day[i + 1] > s->day[i])) {
            continue;
        }
        pde_real pq[PDE_FORECAST_MAX_PARAMS];
        prefix.n = i + 1;
        int e = collocation(x, days - 1, pq);
        prefix.n = s->n;
        if (e == 0) {
            e = pair_error(x, pq, i, &q, &la, &ss);
        }
        if (e != 0) {
            continue; /* a prefix that cannot be fitted says nothing about the band */
        }
        so += q * q;
        sao += la * la;
        outs++;
    }
    x->s = s;
    /* the larger of the in-sample and the out-of-sample figure, each per pair */
    pde_real ri = sr / (pde_real)pairs, ai = sa / (pde_real)pairs;
    pde_real ro = outs > 0 ? so / (pde_real)outs : PDE_R(0), ao = outs > 0 ? sao / (pde_real)outs : PDE_R(0);
    f->radius_rate_sd = pde_sqrt(pde_fmax(ri, ro));
    f->log_area_rate_sd = pde_sqrt(pde_fmax(ai, ao));
    f->band_dof = pairs + outs - 1;
    return 0;
}

static int setup(const pde_forecast_series *s, const pde_forecast_params *params, void *work,
                 size_t work_bytes, cfg *c, layout *l, ctx *x, int *distinct)
{
    if (s == NULL) {
        return PDE_EINVAL;
    }
    int e = get_cfg(s->samples, params, c);
    if (e == 0) {
        e = get_layout(s->n, c, l);
    }
    if (e == 0) {
        e = check_series(s, distinct);
    }
    if (e != 0) {
        return e;
    }
    if (work == NULL || work_bytes < l->total) {
        return PDE_ENOSPC;
    }
    x->c = c;
    x->l = l;
    x->s = s;
    x->work = work;
    x->sm = AT(pde_real, work, l->sm);
    x->basis = AT(pde_real, work, l->basis);
    x->buf = AT(pde_real, work, l->buf);
    x->pred = AT(pde_real, work, l->pred);
    x->hfix = PDE_R(0);
    make_basis(c, x->basis);
    pde_real *dft = AT(pde_real, work, l->dft);
    for (int i = 0; i < s->n; i++) {
        size_t o = (size_t)i * (size_t)c->m;
        smooth(c, s->r + o, x->sm + o, dft);
        for (int j = 0; j < c->m; j++) {
            if (!(x->sm[o + (size_t)j] > PDE_R(0))) {
                return PDE_EDOM; /* a margin that wraps round the centre */
            }
        }
    }
    return 0;
}

int pde_forecast_fit_series(const pde_forecast_series *s, const pde_forecast_params *params,
                            void *work, size_t work_bytes, pde_forecast_fit *fit)
{
    cfg c;
    layout l;
    ctx x;
    int distinct = 0;
    if (fit == NULL) {
        return PDE_EINVAL;
    }
    int e = setup(s, params, work, work_bytes, &c, &l, &x, &distinct);
    if (e != 0) {
        return e;
    }
    if (distinct < PDE_FORECAST_MIN_VISITS) {
        return PDE_EEMPTY;
    }
    int pairs = distinct - 1;
    pde_forecast_fit f;
    pde_memset(&f, 0, sizeof f);
    f.samples = c.m;
    f.harmonics = c.h;
    f.smooth_harmonics = c.smooth;
    f.n_params = c.np;
    f.visits = s->n;
    f.pairs = pairs;
    f.max_step_days = c.max_step;
    e = collocation(&x, pairs, f.p);
    pde_real rss = 0;
    if (e == 0) {
        e = residuals(&x, f.p, AT(pde_real, work, l.res0), &rss);
    }
    if (e != 0) {
        return e;
    }
    f.collocation_rms_mm = pde_sqrt(rss / (pde_real)(pairs * c.m));
    if (c.iterations > 0) {
        e = refine(&x, pairs, f.p, &rss, &f.iterations);
        if (e != 0) {
            return e;
        }
    }
    e = band_rates(&x, f.p, pairs, &f);
    if (e != 0) {
        return e;
    }
    fit_depth(&x, &f);
    *fit = f;
    return 0;
}

int pde_forecast_predict(const pde_forecast_series *s, const pde_forecast_fit *fit, pde_real day,
                         void *work, size_t work_bytes, pde_forecast_out *out)
{
    cfg c;
    layout l;
    ctx x;
    int distinct = 0;
    if (fit == NULL || out == NULL || out->r == NULL || s == NULL) {
        return PDE_EINVAL;
    }
    pde_forecast_params pp = {fit->harmonics, fit->smooth_harmonics, -1, fit->max_step_days};
    int e = setup(s, &pp, work, work_bytes, &c, &l, &x, &distinct);
    if (e != 0) {
        return e;
    }
    if (fit->samples != s->samples || fit->n_params != c.np) {
        return PDE_EINVAL;
    }
    for (int k = 0; k < c.np; k++) {
        if (!pde_isfinite(fit->p[k])) {
            return PDE_EDOM;
        }
    }
    int last = s->n - 1, m = c.m;
    pde_real hz = day - s->day[last];
    if (!pde_isfinite(day)) {
        return PDE_EDOM;
    }
    if (!(hz >= PDE_R(0)) || hz > MAX_HORIZON_DAYS) {
        return PDE_EINVAL;
    }
    const pde_real *rl = x.sm + (size_t)last * (size_t)m;
    e = evolve(&c, x.basis, fit->p, rl, hz, out->r, x.buf);
    if (e != 0) {
        return e;
    }
    pde_real p_last = pde_forecast_polar_area(rl, m), p_fc = pde_forecast_polar_area(out->r, m);
    pde_real a_last = known(s->area, last) ? s->area[last] : p_last;
    pde_real rel_sd = known(s->area_sd, last) ? s->area_sd[last] / a_last : PDE_R(0);
    /* the model's own error rate, at least the floor measured over host-sim's healing
     * series (forecast.h): a few visits can fit each other far better than the future */
    pde_real rate = pde_fmax(fit->log_area_rate_sd, PDE_R(PDE_FORECAST_LOG_AREA_FLOOR_PER_DAY));
    pde_real sa = pde_sqrt(rate * hz * rate * hz + rel_sd * rel_sd);
    pde_real z = t95(fit->band_dof);
    pde_real dr = z * fit->radius_rate_sd * hz;
    for (int j = 0; j < m; j++) {
        if (out->r_lo != NULL) {
            out->r_lo[j] = pde_fmax(out->r[j] - dr, PDE_R(0));
        }
        if (out->r_hi != NULL) {
            out->r_hi[j] = out->r[j] + dr;
        }
    }
    out->day = day;
    out->horizon_days = hz;
    out->planar_area_mm2 = p_fc;
    pde_real ratio = p_fc / p_last;
    out->area_mm2 = a_last * ratio;
    out->area_lo = out->area_mm2 * pde_exp(-z * sa);
    out->area_hi = out->area_mm2 * pde_exp(z * sa);
    pde_real g = fit->depth_gamma, nan = pde_nan();
    pde_real depth_ratio = pde_exp(PDE_R(0.5) * g * pde_log(ratio));
    pde_real sd_d = pde_sqrt(fit->depth_log_sd * fit->depth_log_sd + PDE_R(0.25) * g * g * sa * sa);
    out->depth_mm = out->depth_lo = out->depth_hi = nan;
    out->volume_mm3 = out->volume_lo = out->volume_hi = nan;
    if (known(s->depth, last)) {
        out->depth_mm = s->depth[last] * depth_ratio;
        out->depth_lo = out->depth_mm * pde_exp(-z * sd_d);
        out->depth_hi = out->depth_mm * pde_exp(z * sd_d);
    }
    if (known(s->volume, last)) {
        pde_real k = PDE_R(1) + PDE_R(0.5) * g;
        pde_real sv = pde_sqrt(k * k * sa * sa + fit->depth_log_sd * fit->depth_log_sd +
                               fit->shape_log_sd * fit->shape_log_sd);
        out->volume_mm3 = s->volume[last] * ratio * depth_ratio;
        out->volume_lo = out->volume_mm3 * pde_exp(-z * sv);
        out->volume_hi = out->volume_mm3 * pde_exp(z * sv);
    }
    return 0;
}

/* ---- polygons ------------------------------------------------------------------------------ */

int pde_forecast_polygon_centroid(const pde_real *xy, int n, pde_real *cx, pde_real *cy,
                                  pde_real *area)
{
    if (xy == NULL || n < 3 || cx == NULL || cy == NULL) {
        return PDE_EINVAL;
    }
    /* about the first vertex, for float's sake */
    pde_real x0 = xy[0], y0 = xy[1], a = 0, sx = 0, sy = 0;
    for (int i = 0; i < n; i++) {
        int k = (i + 1) % n;
        pde_real xi = xy[2 * i] - x0, yi = xy[2 * i + 1] - y0;
        pde_real xk = xy[2 * k] - x0, yk = xy[2 * k + 1] - y0;
        pde_real cr = xi * yk - xk * yi;
        a += cr;
        sx += (xi + xk) * cr;
        sy += (yi + yk) * cr;
    }
    if (!pde_isfinite(a)) {
        return PDE_EINVAL;
    }
    if (a == PDE_R(0)) {
        return PDE_EDEGEN;
    }
    *cx = x0 + sx / (PDE_R(3) * a);
    *cy = y0 + sy / (PDE_R(3) * a);
    if (area != NULL) {
        *area = PDE_R(0.5) * a;
    }
    return 0;
}

int pde_forecast_polar_from_polygon(const pde_real *xy, int n, pde_real cx, pde_real cy,
                                    int samples, pde_real *r)
{
    if (xy == NULL || r == NULL || n < 3 || samples < 3 || samples > 65536) {
        return PDE_EINVAL;
    }
    if (!pde_isfinite(cx) || !pde_isfinite(cy)) {
        return PDE_EDOM;
    }
    for (int i = 0; i < 2 * n; i++) {
        if (!pde_isfinite(xy[i])) {
            return PDE_EDOM;
        }
    }
    for (int j = 0; j < samples; j++) {
        pde_real dy, dx;
        pde_sincos(angle(j, samples), &dy, &dx);
        pde_real best = PDE_R(-1);
        for (int i = 0; i < n; i++) {
            int k = (i + 1) % n;
            pde_real ax = xy[2 * i] - cx, ay = xy[2 * i + 1] - cy;
            pde_real ex = xy[2 * k] - xy[2 * i], ey = xy[2 * k + 1] - xy[2 * i + 1];
            /* cx + t d = a + u e: t (d x e) = a x e, u (d x e) = a x d */
            pde_real den = dx * ey - dy * ex;
            if (den == PDE_R(0)) {
                continue;
            }
            pde_real t = (ax * ey - ay * ex) / den, u = (ax * dy - ay * dx) / den;
            /* a ray through a vertex meets both its edges at u = 1 and 0 to round-off */
            pde_real tol = PDE_R(64) * PDE_REAL_EPS;
            if (u >= -tol && u <= PDE_R(1) + tol && t > best) {
                best = t;
            }
        }
        if (!(best > PDE_R(0))) {
            return PDE_EDEGEN;
        }
        r[j] = best;
    }
    return 0;
}
