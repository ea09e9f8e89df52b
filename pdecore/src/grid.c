/*
 * pdecore/grid in pde_real: smoothing, the pde_real multigrid kernels, and inpainting
 * (V- or W-cycle-preconditioned conjugate gradients over the unknowns). The kernels are
 * the shared text of grid_kern.inc; the hierarchy's shape is built by grid_level_fx.c.
 */
#include "grid_impl.h"
#include "pdecore/pdmath.h"

#define GK(name) name##_real
#define GT pde_real
#define GA pde_real
#define GW pde_real
#define GFX 0
#define GDIV(a, d) ((a) * (PDE_R(1) / (pde_real)(d)))
#define GSTORE(a) (a)
#define GINVALID(v) (!pde_isfinite(v))
#define GRELAX(u, a, w, num, den) ((u) - (w) * (a) * ((pde_real)(num) / (pde_real)(den)))
#include "grid_kern.inc"

int32_t pde_grid_to_fx(pde_real v)
{
    if (!pde_isfinite(v)) {
        return v != v ? PDE_GRID_FX_INVALID : (v > PDE_R(0) ? INT32_MAX : INT32_MIN + 1);
    }
    pde_real s = pde_round(v * PDE_R(65536));
    if (s >= PDE_R(2147483647)) {
        return INT32_MAX;
    }
    if (s <= PDE_R(-2147483647)) {
        return INT32_MIN + 1;
    }
    return (int32_t)s;
}

pde_real pde_grid_from_fx(int32_t q)
{
    return (pde_real)q * (PDE_R(1) / PDE_R(65536));
}

static bool grid_ok(const pde_grid *g)
{
    return g != NULL && g->data != NULL && g->label != NULL && g->width >= 1 &&
           g->height >= 1 && g->step >= 1 &&
           (int64_t)g->stride >= (int64_t)(g->width - 1) * g->step + 1 &&
           g->label_stride >= g->width;
}

/* ---- smoothing ---------------------------------------------------------------------------- */

size_t pde_grid_smooth_workspace_size(int width)
{
    if (width < 1) {
        return 0;
    }
    size_t rw = (size_t)width + 4u;
    return pde_align_up(5u * rw * sizeof(pde_real)) + pde_align_up(5u * rw);
}

int pde_grid_smooth(const pde_grid *g, int op, pde_real omega, int steps, void *work,
                    size_t work_bytes)
{
    if (!grid_ok(g) || steps < 0 || !(omega > PDE_R(0)) ||
        (op != PDE_GRID_HARMONIC && op != PDE_GRID_BIHARMONIC) ||
        (op == PDE_GRID_BIHARMONIC && !(omega < PDE_R(0.625))) ||
        (op == PDE_GRID_HARMONIC && !(omega <= PDE_R(1)))) {
        return PDE_EINVAL;
    }
    size_t need = pde_grid_smooth_workspace_size(g->width);
    if (work == NULL || work_bytes < need) {
        return PDE_ENOSPC;
    }
    int y0, y1;
    int err = smooth_check_real(g->data, g->stride, g->step, g->label, g->label_stride,
                                g->width, g->height, &y0, &y1);
    if (err) {
        return err;
    }
    if (y0 > y1 || steps == 0) {
        return 0;
    }
    size_t rw = (size_t)g->width + 4u;
    pde_real *rv = (pde_real *)work;
    uint8_t *rl = (uint8_t *)work + pde_align_up(5u * rw * sizeof(pde_real));
    smooth_grid_real(g->data, g->stride, g->step, g->label, g->label_stride, g->width,
                     g->height, op, omega, steps, y0, y1, rv, rl);
    return 0;
}

/* ---- the pde_real hierarchy ------------------------------------------------------------------ */

int pde_grid_mg_init(const uint8_t *label, int width, int height, int label_stride, int op,
                     int transfer, void *work, size_t work_bytes, pde_grid_mg **mg)
{
    int err = mg_begin_real(label, width, height, label_stride, op, PDE_GRID_REAL, transfer,
                            work, work_bytes, mg);
    if (err) {
        return err;
    }
    err = build_real(*mg);
    if (err) {
        *mg = NULL;
    }
    return err;
}

static bool mg_level_ok(const pde_grid_mg *mg, int level, bool has_coarser)
{
    return mg != NULL && mg->type == PDE_GRID_REAL && level >= 0 &&
           level < mg->nlev - (has_coarser ? 1 : 0);
}

int pde_grid_mg_smooth(pde_grid_mg *mg, int level, int sweeps, bool backward)
{
    if (!mg_level_ok(mg, level, false) || sweeps < 0) {
        return PDE_EINVAL;
    }
    smooth_level_real(mg, level, sweeps, backward);
    return 0;
}

int pde_grid_mg_residual(pde_grid_mg *mg, int level)
{
    if (!mg_level_ok(mg, level, false)) {
        return PDE_EINVAL;
    }
    grid_level *L = &mg->lev[level];
    resid_level_real(mg, level, (pde_real *)L->res, (const pde_real *)L->e,
                     (const pde_real *)L->f);
    return 0;
}

int pde_grid_mg_restrict(pde_grid_mg *mg, int level)
{
    if (!mg_level_ok(mg, level, true)) {
        return PDE_EINVAL;
    }
    restrict_level_real(&mg->lev[level], &mg->lev[level + 1], mg->prolong == PDE_GRID_CUBIC);
    return 0;
}

int pde_grid_mg_prolong(pde_grid_mg *mg, int level)
{
    if (!mg_level_ok(mg, level, true)) {
        return PDE_EINVAL;
    }
    prolong_level_real(&mg->lev[level], &mg->lev[level + 1], mg->prolong == PDE_GRID_CUBIC);
    return 0;
}

/* ---- the coarsest level: banded Cholesky ------------------------------------------------------ */

#define CH(i, j) chol[(size_t)(i) * (size_t)(bw + 1) + (size_t)(bw - ((i) - (j)))]

static int coarse_factor(pde_grid_mg *mg)
{
    int c = mg->nlev - 1;
    grid_level *C = &mg->lev[c];
    size_t cells = (size_t)C->w * (size_t)C->h;
    mg->cidx = (int32_t *)pde_grid__pool(mg, cells * sizeof(int32_t));
    if (mg->cidx == NULL) {
        return PDE_ENOSPC;
    }
    int n = pde_grid__index(C, mg->cidx, 0u);
    mg->nc = n;
    const ptrdiff_t *d = C->d;
    int nd = grid_ns(C->rad);
    int bw = 0;
    for (int ri = 0; ri < C->nruns; ri++) {
        for (int k = 0; k < GRUN_LEN(C->runs[ri]); k++) {
            ptrdiff_t o = C->runs[ri].off + k;
            for (int t = 0; t < nd; t++) {
                int32_t cj = mg->cidx[o + d[t]];
                if (cj >= 0 && mg->cidx[o] - cj > bw) {
                    bw = mg->cidx[o] - cj;
                }
            }
        }
    }
    mg->bw = bw;
    pde_real *chol = (pde_real *)pde_grid__pool(mg, (size_t)n * (size_t)(bw + 1) * sizeof(pde_real));
    if (chol == NULL) {
        return PDE_ENOSPC;
    }
    mg->chol = chol;
    for (size_t k = 0; k < (size_t)n * (size_t)(bw + 1); k++) {
        chol[k] = 0;
    }
    pde_real *e = (pde_real *)C->e;
    for (int ri = 0; ri < C->nruns; ri++) {
        for (int k = 0; k < GRUN_LEN(C->runs[ri]); k++) {
            ptrdiff_t oj = C->runs[ri].off + k;
            int32_t cj = mg->cidx[oj];
            e[oj] = PDE_R(1);
            for (int t = 0; t < nd; t++) {
                int32_t ci = mg->cidx[oj + d[t]];
                if (ci >= cj) {
                    CH(ci, cj) = apply_u_real(mg, c, e, oj + d[t]);
                }
            }
            e[oj] = PDE_R(0);
        }
    }
    for (int i = 0; i < n; i++) {
        int j0 = i - bw > 0 ? i - bw : 0;
        for (int j = j0; j <= i; j++) {
            pde_real s = CH(i, j);
            for (int k = j0; k < j; k++) {
                s -= CH(i, k) * CH(j, k);
            }
            if (i == j) {
                if (!(s > PDE_R(0))) {
                    return PDE_ESINGULAR;
                }
                CH(i, i) = pde_sqrt(s);
            } else {
                CH(i, j) = s / CH(j, j);
            }
        }
    }
    return 0;
}

/* e = A^-1 f on the coarsest level (or GRID_COARSE_SWEEPS symmetric sweeps from e) */
static void coarse_solve(pde_grid_mg *mg)
{
    int c = mg->nlev - 1;
    grid_level *C = &mg->lev[c];
    pde_real *e = (pde_real *)C->e;
    const pde_real *f = (const pde_real *)C->f;
    if (!mg->coarse_chol) {
        for (int k = 0; k < GRID_COARSE_SWEEPS; k++) {
            smooth_level_real(mg, c, 1, false);
            smooth_level_real(mg, c, 1, true);
        }
        return;
    }
    int n = mg->nc, bw = mg->bw;
    const pde_real *chol = (const pde_real *)mg->chol;
    pde_real *y = (pde_real *)C->res;   /* n <= cells: compact scratch */
    int i = 0;
    for (int ri = 0; ri < C->nruns; ri++) {
        for (int k = 0; k < GRUN_LEN(C->runs[ri]); k++) {
            y[i++] = f[C->runs[ri].off + k];
        }
    }
    for (i = 0; i < n; i++) {
        pde_real s = y[i];
        for (int k = i - bw > 0 ? i - bw : 0; k < i; k++) {
            s -= CH(i, k) * y[k];
        }
        y[i] = s / CH(i, i);
    }
    for (i = n - 1; i >= 0; i--) {
        pde_real s = y[i];
        int k1 = i + bw < n - 1 ? i + bw : n - 1;
        for (int k = i + 1; k <= k1; k++) {
            s -= CH(k, i) * y[k];
        }
        y[i] = s / CH(i, i);
    }
    i = 0;
    for (int ri = 0; ri < C->nruns; ri++) {
        for (int k = 0; k < GRUN_LEN(C->runs[ri]); k++) {
            e[C->runs[ri].off + k] = y[i];
            y[i++] = 0;
        }
    }
}

#undef CH

/* ---- cycles, PCG ------------------------------------------------------------------------------ */

static void zero_unknowns(const grid_level *L, pde_real *v)
{
    for (int ri = 0; ri < L->nruns; ri++) {
        for (int k = 0; k < GRUN_LEN(L->runs[ri]); k++) {
            v[L->runs[ri].off + k] = 0;
        }
    }
}

static pde_real dot(const grid_level *L, const pde_real *a, const pde_real *b)
{
    pde_real s = 0;
    for (int ri = 0; ri < L->nruns; ri++) {
        ptrdiff_t o = L->runs[ri].off;
        for (int k = 0; k < GRUN_LEN(L->runs[ri]); k++) {
            s += a[o + k] * b[o + k];
        }
    }
    return s;
}

/* One cycle at level l for A e = f from the current e: nu forward sweeps, the coarse
 * correction (gamma coarse cycles), nu backward sweeps. Symmetric in f -> e when e = 0
 * on entry, so it preconditions conjugate gradients. One call per level below l:
 * recursion depth <= 16 (PDE_GRID_MAXLEV levels; scripts/stack.py counts it). */
static void cycle(pde_grid_mg *mg, int l, int nu, int gamma)
{
    int c = mg->nlev - 1;
    if (l == c) {
        coarse_solve(mg);
        return;
    }
    int cubic = mg->prolong == PDE_GRID_CUBIC;
    grid_level *L = &mg->lev[l], *C = &mg->lev[l + 1];
    smooth_level_real(mg, l, nu, false);
    resid_level_real(mg, l, (pde_real *)L->res, (const pde_real *)L->e, (const pde_real *)L->f);
    restrict_level_real(L, C, cubic);
    for (int g = 0; g < (l + 1 < c ? gamma : 1); g++) {
        cycle(mg, l + 1, nu, gamma);
    }
    prolong_level_real(L, C, cubic);
    smooth_level_real(mg, l, nu, true);
}

/* e(0) = M f(0): one cycle from zero */
static void precondition(pde_grid_mg *mg, int nu, int gamma)
{
    zero_unknowns(&mg->lev[0], (pde_real *)mg->lev[0].e);
    cycle(mg, 0, nu, gamma);
}

static pde_real rnorm(const grid_level *L, const pde_real *r)
{
    return pde_sqrt(dot(L, r, r));
}

static void axpy_runs(const grid_level *L, pde_real *y, pde_real a, const pde_real *x)
{
    for (int ri = 0; ri < L->nruns; ri++) {
        ptrdiff_t o = L->runs[ri].off;
        for (int t = 0; t < GRUN_LEN(L->runs[ri]); t++) {
            y[o + t] += a * x[o + t];
        }
    }
}

/* Solves on level 0: x (knowns in place) -> solution. r lives in f(0), z in e(0), q in
 * res(0). Convergence is judged on the true residual b - A x: conjugate gradients run
 * until their recursive residual reaches tol, then the true one is computed and, if it
 * is not there yet (rounding drift, float builds), they restart from x. A breakdown
 * (p.Ap or r.z not positive: the rounding floor of a nearly singular problem in float)
 * ends the solve with the last iterate. Returns 0 or PDE_ECONV. */
static int solve(pde_grid_mg *mg, const pde_grid_inpaint_params *p, pde_real bnorm,
                 pde_grid_report *rep)
{
    grid_level *L = &mg->lev[0];
    pde_real *x = (pde_real *)mg->x, *pp = (pde_real *)mg->p;
    pde_real *r = (pde_real *)L->f, *z = (pde_real *)L->e, *q = (pde_real *)L->res;
    int nu = p->sweeps, gamma = p->cycle;
    bool plain = p->accel == PDE_GRID_VCYCLE, broke = false;
    resid_level_real(mg, 0, r, x, NULL);
    pde_real rel0 = rnorm(L, r) / bnorm;
    pde_real rel = rel0;
    int k = 0;
    while (rel > p->tol && k < p->max_cycles && !broke) {
        if (plain) {
            precondition(mg, nu, gamma);
            axpy_runs(L, x, PDE_R(1), z);
            k++;
        } else {
            precondition(mg, nu, gamma);
            k++;
            for (int ri = 0; ri < L->nruns; ri++) {
                ptrdiff_t o = L->runs[ri].off;
                for (int t = 0; t < GRUN_LEN(L->runs[ri]); t++) {
                    pp[o + t] = z[o + t];
                }
            }
            pde_real rz = dot(L, r, z);
            for (;;) {
                resid_level_real(mg, 0, q, pp, NULL);   /* q = -A p */
                pde_real pq = -dot(L, pp, q);
                if (!(pq > PDE_R(0)) || !(rz > PDE_R(0))) {
                    broke = true;
                    break;
                }
                pde_real alpha = rz / pq;
                axpy_runs(L, x, alpha, pp);
                axpy_runs(L, r, alpha, q);
                if (rnorm(L, r) / bnorm <= p->tol || k >= p->max_cycles) {
                    break;
                }
                precondition(mg, nu, gamma);
                k++;
                pde_real rz1 = dot(L, r, z);
                pde_real beta = rz1 / rz;
                rz = rz1;
                for (int ri = 0; ri < L->nruns; ri++) {
                    ptrdiff_t o = L->runs[ri].off;
                    for (int t = 0; t < GRUN_LEN(L->runs[ri]); t++) {
                        pp[o + t] = z[o + t] + beta * pp[o + t];
                    }
                }
            }
        }
        resid_level_real(mg, 0, r, x, NULL);
        rel = rnorm(L, r) / bnorm;
    }
    rep->cycles = k;
    rep->rel_residual = rel;
    rep->rate = PDE_R(0);
    if (k > 0 && rel0 > PDE_R(0) && rel > PDE_R(0)) {
        rep->rate = pde_exp(pde_log(rel / rel0) / (pde_real)k);
    }
    return rel <= p->tol ? 0 : PDE_ECONV;
}

/* ---- inpainting ------------------------------------------------------------------------------ */

void pde_grid_inpaint_defaults(pde_grid_inpaint_params *p, int op)
{
    if (p != NULL) {
        pde_memset(p, 0, sizeof(*p));
        p->op = op;
    }
}

/* The parameters in force: p's fields, each zero one (and all of them when p is NULL)
 * replaced by its default. */
static void params_resolve(const pde_grid_inpaint_params *p, pde_grid_inpaint_params *out)
{
    if (p != NULL) {
        *out = *p;
    } else {
        pde_memset(out, 0, sizeof(*out));
    }
    if (out->op == 0) {
        out->op = PDE_GRID_BIHARMONIC;
    }
    if (out->tol == PDE_R(0)) {
        out->tol = PDE_REAL_IS_FLOAT ? PDE_R(1e-5) : PDE_R(1e-6);
    }
    if (out->max_cycles == 0) {
        out->max_cycles = 40;
    }
    if (out->sweeps == 0) {
        out->sweeps = out->op == PDE_GRID_BIHARMONIC ? 2 : 1;
    }
    if (out->cycle == 0) {
        out->cycle = out->op == PDE_GRID_BIHARMONIC ? 2 : 1;
    }
}

static bool params_ok(const pde_grid_inpaint_params *p)
{
    return p != NULL && (p->op == PDE_GRID_HARMONIC || p->op == PDE_GRID_BIHARMONIC) &&
           p->tol > PDE_R(0) && p->max_cycles >= 1 && p->sweeps >= 1 && p->sweeps <= 8 &&
           (p->cycle == 1 || p->cycle == 2) &&
           (p->accel == PDE_GRID_PCG || p->accel == PDE_GRID_VCYCLE) &&
           (p->transfer == PDE_GRID_TRANSFER_AUTO || p->transfer == PDE_GRID_LINEAR ||
            p->transfer == PDE_GRID_CUBIC) &&
           (p->flags & ~7u) == 0u;
}

static void report_init(pde_grid_report *rep)
{
    pde_memset(rep, 0, sizeof(*rep));
    rep->x = rep->y = -1;
}

/* scan + plan shared by the query and the solve; rep->why set on failure */
static int inpaint_plan(const pde_grid *g, const pde_grid_inpaint_params *p, grid_scan *s,
                        grid_plan *pl, pde_grid_report *rep)
{
    if (!grid_ok(g) || !params_ok(p)) {
        rep->why = PDE_GRID_WHY_ARGUMENT;
        return PDE_EINVAL;
    }
    int err = scan_real(g->data, g->stride, g->step, g->label, g->label_stride, g->width,
                        g->height, (p->flags & PDE_GRID_INPAINT_REFUSE_NONFINITE) != 0u, s);
    if (err) {
        rep->why = err == PDE_EDOM ? PDE_GRID_WHY_NONFINITE : PDE_GRID_WHY_LABEL;
        rep->x = s->bad_x;
        rep->y = s->bad_y;
        return err;
    }
    rep->n_unknown = s->n_unknown;
    rep->n_promoted = s->n_promoted;
    if (s->n_unknown == 0) {
        return 0;
    }
    err = pde_grid__plan_make(s, p->op, PDE_GRID_REAL, grid_transfer(p->op, p->transfer), 1, pl);
    if (err) {
        rep->why = PDE_GRID_WHY_TOO_LARGE;
    }
    return err;
}

size_t pde_grid_inpaint_workspace_size(const pde_grid *g, const pde_grid_inpaint_params *params)
{
    grid_scan s;
    grid_plan pl;
    pde_grid_report rep;
    pde_grid_inpaint_params p;
    report_init(&rep);
    params_resolve(params, &p);
    int err = inpaint_plan(g, &p, &s, &pl, &rep);
    if (err || s.n_unknown == 0) {
        return 0;
    }
    return pl.bytes;
}

size_t pde_grid_inpaint_workspace_bound(int width, int height, const pde_grid_inpaint_params *params)
{
    pde_grid_inpaint_params pr;
    params_resolve(params, &pr);
    const pde_grid_inpaint_params *p = &pr;
    if (width < 1 || height < 1 || !params_ok(p) || (int64_t)width * height > ((int64_t)1 << 30)) {
        return 0;
    }
    /* every sample unknown: the most unknowns at every level and the largest windows;
     * the coarsest level's banded factor is counted at its cap */
    grid_scan s;
    pde_grid__scan_init(&s, width, height);
    s.n_unknown = width * height;
    s.bx0 = s.by0 = 0;
    s.bx1 = width - 1;
    s.by1 = height - 1;
    for (int l = 0; l < PDE_GRID_MAXLEV; l++) {
        int64_t cw = ((int64_t)width + ((int64_t)1 << l) - 1) >> l;
        int64_t ch = ((int64_t)height + ((int64_t)1 << l) - 1) >> l;
        s.count[l] = (int)(cw * ch);
    }
    grid_plan pl;
    if (pde_grid__plan_make(&s, p->op, PDE_GRID_REAL, grid_transfer(p->op, p->transfer), 1, &pl) != 0) {
        return 0;
    }
    size_t chol = pde_align_up((size_t)GRID_CHOL_MAX * sizeof(pde_real)) +
                  pde_align_up((size_t)(width + 2 * GRID_PAD) * (size_t)(height + 2 * GRID_PAD) *
                               sizeof(int32_t));
    return pl.bytes + chol;
}

static pde_real *sample(const pde_grid *g, const grid_level *L, ptrdiff_t o)
{
    int x = L->ox + (int)(o % L->w), y = L->oy + (int)(o / L->w);
    return g->data + (ptrdiff_t)y * g->stride + (ptrdiff_t)x * g->step;
}

int pde_grid_inpaint(const pde_grid *g, const pde_grid_inpaint_params *params, void *work,
                     size_t work_bytes, pde_grid_report *rep)
{
    pde_grid_inpaint_params pr;
    params_resolve(params, &pr);
    const pde_grid_inpaint_params *p = &pr;
    pde_grid_report local;
    if (rep == NULL) {
        rep = &local;
    }
    report_init(rep);
    grid_scan s;
    grid_plan pl;
    int err = inpaint_plan(g, p, &s, &pl, rep);
    if (err || s.n_unknown == 0) {
        return err;
    }
    if (work == NULL || work_bytes < pl.fixed) {
        rep->why = PDE_GRID_WHY_WORKSPACE;
        return PDE_ENOSPC;
    }
    pde_grid_mg *mg = (pde_grid_mg *)work;
    pde_grid__layout(mg, &pl, &s, p->op, PDE_GRID_REAL, grid_transfer(p->op, p->transfer), 1, work,
                work_bytes);
    grid_level *L = &mg->lev[0];
    fill_lab0_real(L, g->data, g->stride, g->step, g->label, g->label_stride, g->width,
                   g->height);
    err = pde_grid__build0(mg, &rep->x, &rep->y);
    if (err) {
        rep->why = PDE_GRID_WHY_NO_KNOWN;
        return err;
    }
    rep->levels = mg->nlev;
    rep->n_free = L->n_generic;
    if ((p->flags & PDE_GRID_INPAINT_REFUSE_FREE) && L->n_generic > 0) {
        for (int ri = 0; ri < L->nruns; ri++) {
            if (GRUN_FLAGS(L->runs[ri]) & GL_GENERIC) {
                rep->x = L->ox + (int)(L->runs[ri].off % L->w);
                rep->y = L->oy + (int)(L->runs[ri].off / L->w);
                break;
            }
        }
        rep->why = PDE_GRID_WHY_FREE;
        return PDE_EUNSUP;
    }
    err = build_real(mg);
    if (!err && mg->coarse_chol) {
        err = coarse_factor(mg);
    }
    rep->work_used = mg->bytes_used;
    if (err) {
        rep->why = err == PDE_ENOSPC ? PDE_GRID_WHY_WORKSPACE : PDE_GRID_WHY_NO_KNOWN;
        return err;
    }
    /* the offset c: the mean of the known samples next to the unknowns. The solver works
     * on x = u - c, which A does not see (A c = 0) but rounding does. */
    ptrdiff_t sw = L->w;
    const ptrdiff_t nb[4] = { -1, 1, -sw, sw };
    pde_real csum = 0;
    int cn = 0;
    for (int ri = 0; ri < L->nruns; ri++) {
        for (int k = 0; k < GRUN_LEN(L->runs[ri]); k++) {
            ptrdiff_t o = L->runs[ri].off + k;
            for (int t = 0; t < 4; t++) {
                if ((L->lab[o + nb[t]] & GL_MASK) == PDE_GRID_KNOWN) {
                    csum += *sample(g, L, o + nb[t]);
                    cn++;
                }
            }
        }
    }
    pde_real c = cn > 0 ? csum / (pde_real)cn : PDE_R(0);
    pde_real *x = (pde_real *)mg->x;
    for (int j = 0; j < L->h; j++) {
        for (int i = 0; i < L->w; i++) {
            ptrdiff_t o = grid_off(L, i, j);
            if ((L->lab[o] & GL_MASK) == PDE_GRID_KNOWN) {
                x[o] = *sample(g, L, o) - c;
            }
        }
    }
    /* |b|: the residual with the unknowns at 0 */
    resid_level_real(mg, 0, (pde_real *)L->f, x, NULL);
    pde_real bnorm = rnorm(L, (const pde_real *)L->f);
    if (p->flags & PDE_GRID_INPAINT_USE_GUESS) {
        for (int ri = 0; ri < L->nruns; ri++) {
            for (int k = 0; k < GRUN_LEN(L->runs[ri]); k++) {
                ptrdiff_t o = L->runs[ri].off + k;
                pde_real v = *sample(g, L, o);
                if (pde_isfinite(v)) {
                    x[o] = v - c;
                }
            }
        }
    }
    if (bnorm > PDE_R(0)) {
        err = solve(mg, p, bnorm, rep);
    } else {
        zero_unknowns(L, x);   /* the known samples are constant: u = c exactly */
    }
    for (int ri = 0; ri < L->nruns; ri++) {
        for (int k = 0; k < GRUN_LEN(L->runs[ri]); k++) {
            ptrdiff_t o = L->runs[ri].off + k;
            *sample(g, L, o) = x[o] + c;
        }
    }
    if (err) {
        rep->why = PDE_GRID_WHY_NOT_CONVERGED;
    }
    return err;
}
