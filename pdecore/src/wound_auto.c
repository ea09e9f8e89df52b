/*
 * The automatic margin: from an aim point, the connected region that lies below a
 * robust skin estimate or differs in reflectance, traced to sub-pixel accuracy by
 * marching squares on a smoothed indicator. Two passes: the skin is first fitted on an
 * annulus of the search window and a rough region found on a grid of every other
 * pixel; then the skin is refitted on the whole window outside that region and the
 * margin traced at full resolution near it.
 */
#include "wound_internal.h"
#include "pdecore/fit.h"

#define MAX_SAMPLES 4096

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
    pde_real *ind, *wgt, *sm, *tmp1, *tmp2, *lw;
    int *sidx;
    pde_real *sval, *sa, *sb;
    void *fitw; /* pde_fit_robust's workspace for MAX_SAMPLES */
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
    s->lw = pde_wound__take(a, sizeof(pde_real) * n);
    s->sidx = pde_wound__take(a, sizeof(int) * MAX_SAMPLES);
    s->sval = pde_wound__take(a, sizeof(pde_real) * MAX_SAMPLES);
    s->sa = pde_wound__take(a, sizeof(pde_real) * MAX_SAMPLES);
    s->sb = pde_wound__take(a, sizeof(pde_real) * MAX_SAMPLES);
    s->fitw = pde_wound__take(a, pde_fit_workspace_size(MAX_SAMPLES));
    s->wind = pde_wound__take(a, sizeof(int) * (size_t)(ww + 1));
}

size_t pde_wound_auto_workspace_size(const pde_wound_auto_params *p)
{
    aparams a;
    pde_wound_auto_params zero;
    pde_memset(&zero, 0, sizeof(zero));
    if (params_of(p != NULL ? p : &zero, &a) != 0) {
        return 0;
    }
    int side = 2 * a.h + 1;
    pde_wound__arena ar = {NULL, 0, 0};
    aspace s;
    carve(&ar, side * side, side, &s);
    return ar.used;
}

/* ---- robust statistics --------------------------------------------------------------- */

/* The skin's robust fit of val ~ poly(sa, sb) over ns samples (pdecore/fit: at most 10
 * solves, fewer once the scale settles within 1%), into *f. Returns 0 or PDE_EEMPTY. */
static int robust_poly(const pde_real *sa, const pde_real *sb, const pde_real *val, int ns,
                       int degree, pde_real floor_scale, void *work, pde_fit_poly *f)
{
    pde_fit_params fp = {degree, 10, floor_scale, PDE_R(0.01)};
    int err = pde_fit_robust(sa, sb, val, ns, &fp, f, work, pde_fit_workspace_size(MAX_SAMPLES));
    return err ? PDE_EEMPTY : 0;
}

/* ---- the skin model --------------------------------------------------------------------- */

typedef struct skin {
    const pde_wound_surface *s;
    int fx0, fy0, fw, fh;     /* the search window, full resolution */
    const pde_real *lw;       /* ln(white) per window pixel, NaN where invalid; or NULL */
    pde_real ax, ay, h;       /* aim point, window half-size */
    pde_real c[3], e1[3], e2[3], n[3], rho; /* the skin's plane and in-plane axes */
    int degree;
    pde_fit_poly fit, gfit;   /* the height over the plane; ln(white) over the window */
    pde_real scale, gscale, trefl;
    bool have_white;
} skin;

/* The indicator's grid: nodes at pixels (x0 + st i, y0 + st j), i < w, j < h, inside
 * the search window. */
typedef struct grid {
    int x0, y0, w, h, st;
} grid;

/* ln(white) at pixel (x, y) of the window */
static bool white_at(const skin *k, int x, int y, pde_real *l)
{
    if (k->lw == NULL) {
        return false;
    }
    *l = k->lw[(y - k->fy0) * k->fw + (x - k->fx0)];
    return pde_isfinite(*l);
}

/* Collects the valid window pixels in the annulus [r0, r1] about the aim point that
 * are not excluded (excl != NULL and excl > 0), on every st-th row and column with the
 * smallest st that keeps them within MAX_SAMPLES. Returns their number. */
static int collect(const skin *k, pde_real r0, pde_real r1, const pde_real *excl, int *idx)
{
    for (int st = 1;; st++) {
        int n = 0;
        for (int j = 0; j < k->fh; j += st) {
            for (int i = 0; i < k->fw; i += st) {
                pde_real dx = (pde_real)(k->fx0 + i) - k->ax, dy = (pde_real)(k->fy0 + j) - k->ay;
                pde_real r2 = dx * dx + dy * dy;
                int id = j * k->fw + i;
                pde_real q[3];
                if (r2 < r0 * r0 || r2 > r1 * r1 || (excl != NULL && excl[id] > PDE_R(0)) ||
                    !pde_wound__get(k->s, k->fx0 + i, k->fy0 + j, q)) {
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
    (void)pde_wound__get(k->s, k->fx0 + idx[0] % k->fw, k->fy0 + idx[0] / k->fw, ref);
    for (int q = 0; q < ns; q++) {
        (void)pde_wound__get(k->s, k->fx0 + idx[q] % k->fw, k->fy0 + idx[q] / k->fw, p);
        for (int c = 0; c < 3; c++) {
            mean[c] += p[c] - ref[c];
        }
    }
    for (int c = 0; c < 3; c++) {
        mean[c] /= (pde_real)ns;
    }
    pde_real cov[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    for (int q = 0; q < ns; q++) {
        (void)pde_wound__get(k->s, k->fx0 + idx[q] % k->fw, k->fy0 + idx[q] / k->fw, p);
        pde_real d[3] = {p[0] - ref[0] - mean[0], p[1] - ref[1] - mean[1], p[2] - ref[2] - mean[2]};
        for (int r = 0; r < 3; r++) {
            for (int c = 0; c < 3; c++) {
                cov[3 * r + c] += d[r] * d[c];
            }
        }
    }
    pde_real ev[3], V[9];
    pde_linalg_sym3_eig(cov, ev, V);
    for (int c = 0; c < 3; c++) {
        k->c[c] = ref[c] + mean[c];
        k->n[c] = V[3 * c];
        k->e1[c] = V[3 * c + 2];
    }
    if (pde_wound__dot3(k->n, k->c) > PDE_R(0)) {
        for (int c = 0; c < 3; c++) {
            k->n[c] = -k->n[c];
        }
    }
    pde_wound__cross3(k->n, k->e1, k->e2);
    /* in-plane coordinates scaled to about [-1, 1] for the polynomial's conditioning */
    k->rho = pde_fmax(PDE_R(2) * pde_sqrt((ev[2] + ev[1]) / (pde_real)ns), PDE_R(1));
    for (int q = 0; q < ns; q++) {
        (void)pde_wound__get(k->s, k->fx0 + idx[q] % k->fw, k->fy0 + idx[q] / k->fw, p);
        pde_real d[3] = {p[0] - k->c[0], p[1] - k->c[1], p[2] - k->c[2]};
        w->sval[q] = pde_wound__dot3(d, k->n);
        w->sa[q] = pde_wound__dot3(d, k->e1) / k->rho;
        w->sb[q] = pde_wound__dot3(d, k->e2) / k->rho;
    }
    if (robust_poly(w->sa, w->sb, w->sval, ns, k->degree, PDE_R(0.005), w->fitw, &k->fit) != 0) {
        return PDE_EEMPTY;
    }
    k->scale = k->fit.scale;
    k->have_white = false;
    if (k->lw != NULL) {
        int nv = 0;
        for (int q = 0; q < ns; q++) {
            int x = k->fx0 + idx[q] % k->fw, y = k->fy0 + idx[q] / k->fw;
            pde_real l;
            if (white_at(k, x, y, &l)) {
                w->sa[nv] = ((pde_real)x - k->ax) / k->h;
                w->sb[nv] = ((pde_real)y - k->ay) / k->h;
                w->sval[nv] = l;
                nv++;
            }
        }
        if (nv >= 30) {
            if (robust_poly(w->sa, w->sb, w->sval, nv, 2, PDE_R(0.002), w->fitw, &k->gfit) == 0 &&
                k->gfit.scale > PDE_R(0)) {
                k->gscale = k->gfit.scale;
                k->have_white = true;
            }
        }
    }
    return 0;
}

/* The raw indicator at pixel (x, y): max(below / ttrace - 1, |ln r| / trefl - 1), the
 * depth part clamped to [-1, dmax] (dmax reaches the detection level) and the
 * reflectance part to [-1, 1] (a step's zero crossing stays at the step). false
 * where neither is known. *refl: the reflectance part is at its detection level. */
static bool raw_indicator(const skin *k, int x, int y, pde_real ttrace, pde_real dmax,
                          pde_real *v, bool *refl)
{
    bool have = false;
    pde_real p[3];
    *v = -PDE_R(1);
    *refl = false;
    if (pde_wound__get(k->s, x, y, p)) {
        pde_real d[3] = {p[0] - k->c[0], p[1] - k->c[1], p[2] - k->c[2]};
        pde_real a = pde_wound__dot3(d, k->e1) / k->rho, b = pde_wound__dot3(d, k->e2) / k->rho;
        pde_real below = pde_fit_eval(&k->fit, a, b) - pde_wound__dot3(d, k->n);
        *v = pde_fmax(-PDE_R(1), pde_fmin(below / ttrace - PDE_R(1), dmax));
        have = true;
    }
    pde_real l;
    if (k->have_white && white_at(k, x, y, &l)) {
        pde_real a = ((pde_real)x - k->ax) / k->h, b = ((pde_real)y - k->ay) / k->h;
        pde_real r = pde_fabs(l - pde_fit_eval(&k->gfit, a, b)) / k->trefl - PDE_R(1);
        *refl = r > PDE_R(0);
        r = pde_fmax(-PDE_R(1), pde_fmin(r, PDE_R(1)));
        *v = have ? pde_fmax(*v, r) : r;
        have = true;
    }
    return have;
}

/* the raw indicator on the grid, then its normalised 5x5 binomial smoothing into sm */
static void indicate(const skin *k, const grid *g, pde_real ttrace, pde_real dmax, aspace *w)
{
    for (int j = 0; j < g->h; j++) {
        for (int i = 0; i < g->w; i++) {
            int id = j * g->w + i;
            pde_real v;
            bool refl;
            bool have = raw_indicator(k, g->x0 + g->st * i, g->y0 + g->st * j, ttrace, dmax, &v, &refl);
            w->wgt[id] = have ? PDE_R(1) : PDE_R(0);
            w->ind[id] = have ? v : PDE_R(0);
        }
    }
    static const pde_real K[5] = {PDE_R(0.0625), PDE_R(0.25), PDE_R(0.375), PDE_R(0.25), PDE_R(0.0625)};
    /* horizontal: tmp1 = K * (ind wgt), tmp2 = K * wgt */
    for (int j = 0; j < g->h; j++) {
        for (int i = 0; i < g->w; i++) {
            pde_real a = PDE_R(0), b = PDE_R(0);
            for (int t = -2; t <= 2; t++) {
                int ii = i + t;
                if (ii < 0 || ii >= g->w) {
                    continue;
                }
                int id = j * g->w + ii;
                a += K[t + 2] * w->ind[id] * w->wgt[id];
                b += K[t + 2] * w->wgt[id];
            }
            w->tmp1[j * g->w + i] = a;
            w->tmp2[j * g->w + i] = b;
        }
    }
    for (int j = 0; j < g->h; j++) {
        for (int i = 0; i < g->w; i++) {
            pde_real a = PDE_R(0), b = PDE_R(0);
            for (int t = -2; t <= 2; t++) {
                int jj = j + t;
                if (jj < 0 || jj >= g->h) {
                    continue;
                }
                a += K[t + 2] * w->tmp1[jj * g->w + i];
                b += K[t + 2] * w->tmp2[jj * g->w + i];
            }
            pde_real v = b > PDE_R(0.05) ? a / b : -PDE_R(1);
            /* no exact zeros: a crossing never falls on a node */
            w->sm[j * g->w + i] = v == PDE_R(0) ? -PDE_R(1e-6) : v;
        }
    }
}

/* ---- marching squares ------------------------------------------------------------------ */

typedef struct tracer {
    const pde_real *f;     /* values on the grid */
    grid g;
    pde_real ax, ay;       /* aim point, image coordinates */
    pde_real *xy;
    int cap, n;
    int wind;              /* crossings of the half-line y = ay, x > ax */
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
    return t->f[j * t->g.w + i];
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
    pde_real s = fa / (fa - fb), st = (pde_real)t->g.st;
    *x = (pde_real)t->g.x0 + st * ((pde_real)ia + s * (pde_real)(ib - ia));
    *y = (pde_real)t->g.y0 + st * ((pde_real)ja + s * (pde_real)(jb - ja));
}

/* Traces the closed zero contour through cell (ci, cj) entered by edge e (edges 0 top,
 * 1 right, 2 bottom, 3 left). Returns 0, or PDE_ERANGE when it leaves the grid. */
static int trace(tracer *t, int ci, int cj, int e)
{
    int c0i = ci, c0j = cj, e0 = e;
    t->n = 0;
    t->wind = 0;
    t->have_prev = false;
    long guard = 4L * (long)t->g.w * (long)t->g.h + 8;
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
                if (k != e) {
                    other = k;
                }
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
        if (ci < 0 || cj < 0 || ci > t->g.w - 2 || cj > t->g.h - 2) {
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
        while (i + 1 < t->g.w && !(fval(t, i, sj) > PDE_R(0) && !(fval(t, i + 1, sj) > PDE_R(0)))) {
            i++;
        }
        if (i + 1 >= t->g.w) {
            return PDE_ERANGE;
        }
        /* the crossing is on the edge (i, sj)-(i+1, sj): top edge of the cell below, or
         * bottom edge of the cell above on the grid's last row */
        int err = sj + 1 < t->g.h ? trace(t, i, sj, 0) : trace(t, i, sj - 1, 2);
        if (err) {
            return err;
        }
        if (t->wind != 0) {
            return 0;
        }
        i++;
    }
}

/* The region inside the contour holds at least 4 grid nodes at the detection level:
 * below the skin by the detection depth (raw depth indicator >= dlev) or of other
 * reflectance. */
static bool detected(const skin *k, const grid *g, aspace *w, const pde_real *xy, int n,
                     pde_real ttrace, pde_real dmax, pde_real dlev)
{
    int hits = 0, span = (g->w - 1) * g->st + 1;
    for (int j = 0; j < g->h && hits < 4; j++) {
        pde_wound__wind_row(xy, n, (pde_real)g->x0, (pde_real)(g->y0 + g->st * j), span, w->wind);
        for (int i = 0; i < g->w; i++) {
            if (w->wind[g->st * i] == 0) {
                continue;
            }
            pde_real v;
            bool refl;
            if (raw_indicator(k, g->x0 + g->st * i, g->y0 + g->st * j, ttrace, dmax, &v, &refl) &&
                (v >= dlev * (PDE_R(1) - PDE_R(1e-6)) || refl)) {
                hits++;
            }
        }
    }
    return hits >= 4;
}

/* The indicator on grid g and the contour round the aim point (ai, aj). Returns
 * PDE_WOUND_AUTO_OK or the reason it failed. */
static int region(const skin *k, const grid *g, aspace *w, tracer *t, int ai, int aj,
                  pde_real ttrace, pde_real dmax, pde_real dlev)
{
    indicate(k, g, ttrace, dmax, w);
    t->f = w->sm;
    t->g = *g;
    /* start from the strongest node within 2 px of the aim point */
    int si = -1, sj = -1;
    pde_real best = PDE_R(0);
    for (int j = 0; j < g->h; j++) {
        int y = g->y0 + g->st * j;
        if (y < aj - 2 || y > aj + 2) {
            continue;
        }
        for (int i = 0; i < g->w; i++) {
            int x = g->x0 + g->st * i;
            if (x < ai - 2 || x > ai + 2) {
                continue;
            }
            pde_real v = w->sm[j * g->w + i];
            if (v > best) {
                best = v;
                si = i;
                sj = j;
            }
        }
    }
    if (si < 0) {
        return PDE_WOUND_AUTO_NO_REGION;
    }
    if (find_contour(t, si, sj) != 0) {
        return PDE_WOUND_AUTO_OPEN;
    }
    if (t->n <= t->cap && !detected(k, g, w, t->xy, t->n, ttrace, dmax, dlev)) {
        return PDE_WOUND_AUTO_NO_REGION;
    }
    return PDE_WOUND_AUTO_OK;
}

/* ---- the proposal ------------------------------------------------------------------------ */

static int give(pde_wound_auto_info *info, int reason, int code)
{
    if (info != NULL) {
        info->reason = reason;
    }
    return code;
}

static int code_of(int reason)
{
    return reason == PDE_WOUND_AUTO_OPEN ? PDE_ERANGE : PDE_EDEGEN;
}

int pde_wound_auto_margin(const pde_wound_surface *surf, const pde_cview *white,
                          const pde_wound_auto_params *p, pde_real *xy, int cap, int *n_out,
                          pde_wound_auto_info *info, void *work, size_t work_bytes)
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
    size_t need = pde_wound_auto_workspace_size(p);
    if (work == NULL || work_bytes < need) {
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
    k.ax = p->aim_x;
    k.ay = p->aim_y;
    k.h = (pde_real)A.h;
    k.degree = A.degree;
    int ai = (int)pde_round(p->aim_x), aj = (int)pde_round(p->aim_y);
    k.fx0 = pde_imax(0, ai - A.h);
    k.fy0 = pde_imax(0, aj - A.h);
    k.fw = pde_imin(surf->width - 1, ai + A.h) - k.fx0 + 1;
    k.fh = pde_imin(surf->height - 1, aj + A.h) - k.fy0 + 1;
    if (k.fw < 8 || k.fh < 8) {
        return give(info, PDE_WOUND_AUTO_OUTSIDE, PDE_ERANGE);
    }
    pde_wound__arena ar = {work, 0, work_bytes};
    aspace w;
    carve(&ar, k.fw * k.fh, k.fw, &w);
    if (white != NULL && white->data != NULL) {
        for (int j = 0; j < k.fh; j++) {
            const pde_real *row = white->data + (size_t)(k.fy0 + j) * (size_t)white->stride + (size_t)k.fx0;
            for (int i = 0; i < k.fw; i++) {
                pde_real v = row[i];
                w.lw[j * k.fw + i] = pde_isfinite(v) && v > PDE_R(0) ? pde_log(v) : pde_nan();
            }
        }
        k.lw = w.lw;
    }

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
    t.ax = p->aim_x;
    t.ay = p->aim_y;
    t.xy = xy;
    t.cap = cap;
    pde_real tdetect = A.depth, ttrace = A.trace;
    int ns = 0;
    grid g0 = {k.fx0, k.fy0, k.fw, k.fh, 1};
    if (k.fw >= 96 && k.fh >= 96) {
        g0.st = 2;
        g0.w = (k.fw - 1) / 2 + 1;
        g0.h = (k.fh - 1) / 2 + 1;
    }
    for (int pass = 0; pass < 2; pass++) {
        if (pass == 0) {
            ns = collect(&k, PDE_R(0.5) * k.h, k.h, NULL, w.sidx);
        } else {
            /* refit outside the first region: its inside and where its indicator was
             * near the threshold, marked at full resolution in tmp1 */
            for (int j = 0; j < k.fh; j++) {
                int gj = pde_imin(g0.h - 1, (j + g0.st / 2) / g0.st);
                if (t.n <= cap) {
                    pde_wound__wind_row(xy, t.n, (pde_real)k.fx0, (pde_real)(k.fy0 + j), k.fw, w.wind);
                }
                for (int i = 0; i < k.fw; i++) {
                    int gi = pde_imin(g0.w - 1, (i + g0.st / 2) / g0.st);
                    bool ex = w.sm[gj * g0.w + gi] > -PDE_R(0.5) || (t.n <= cap && w.wind[i] != 0);
                    w.tmp1[j * k.fw + i] = ex ? PDE_R(1) : PDE_R(0);
                }
            }
            ns = collect(&k, PDE_R(0), PDE_R(2) * k.h, w.tmp1, w.sidx);
        }
        err = fit_skin(&k, w.sidx, ns, &w);
        if (err || k.scale > PDE_R(1.5)) {
            return give(info, PDE_WOUND_AUTO_NOT_ON_SKIN, PDE_EEMPTY);
        }
        tdetect = pde_fmax(A.depth, PDE_R(5) * k.scale);
        ttrace = pde_fmin(tdetect, pde_fmax(A.trace, PDE_R(3) * k.scale));
        k.trefl = pde_fmax(A.refl, k.have_white ? PDE_R(5) * k.gscale : PDE_R(0));
        pde_real dlev = tdetect / ttrace - PDE_R(1), dmax = pde_fmax(PDE_R(1), dlev);
        int reason;
        if (pass == 0) {
            reason = region(&k, &g0, &w, &t, ai, aj, ttrace, dmax, dlev);
        } else {
            /* the margin lies near the first contour: trace it at full resolution on that
             * contour's bounding box, padded, and on the whole window only if it reaches
             * the box's edge */
            grid g1 = {k.fx0, k.fy0, k.fw, k.fh, 1};
            grid box = g1;
            if (t.n <= cap) {
                pde_real bx0 = xy[0], bx1 = xy[0], by0 = xy[1], by1 = xy[1];
                for (int q = 1; q < t.n; q++) {
                    bx0 = pde_fmin(bx0, xy[2 * q]);
                    bx1 = pde_fmax(bx1, xy[2 * q]);
                    by0 = pde_fmin(by0, xy[2 * q + 1]);
                    by1 = pde_fmax(by1, xy[2 * q + 1]);
                }
                int pad = pde_imax(12, (int)(PDE_R(0.25) * pde_fmax(bx1 - bx0, by1 - by0)));
                box.x0 = pde_imax(k.fx0, (int)pde_floor(bx0) - pad);
                box.y0 = pde_imax(k.fy0, (int)pde_floor(by0) - pad);
                box.w = pde_imin(k.fx0 + k.fw - 1, (int)pde_floor(bx1) + 1 + pad) - box.x0 + 1;
                box.h = pde_imin(k.fy0 + k.fh - 1, (int)pde_floor(by1) + 1 + pad) - box.y0 + 1;
            }
            reason = region(&k, &box, &w, &t, ai, aj, ttrace, dmax, dlev);
            if (reason == PDE_WOUND_AUTO_OPEN && (box.w != g1.w || box.h != g1.h)) {
                reason = region(&k, &g1, &w, &t, ai, aj, ttrace, dmax, dlev);
            }
        }
        if (reason != PDE_WOUND_AUTO_OK) {
            return give(info, reason, code_of(reason));
        }
    }
    if (info != NULL) {
        info->skin_scale_mm = k.scale;
        info->reflectance_scale = k.have_white ? k.gscale : PDE_R(0);
        info->depth_threshold_mm = tdetect;
        info->trace_depth_mm = ttrace;
        info->reflectance_threshold = k.have_white ? k.trefl : PDE_R(0);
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
