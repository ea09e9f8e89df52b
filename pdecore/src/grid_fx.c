/*
 * pdecore/grid in Q16.16: smoothing and the multigrid kernels in integer arithmetic
 * (int64 accumulation, one rounding to nearest per stored result, saturation to int32),
 * and the type-independent multigrid hierarchy API. No floating point: the Cortex-M0+
 * object must reference no __aeabi_f* / __aeabi_d* routine (scripts/check-symbols.sh).
 */
#include "grid_impl.h"

static inline int32_t relax_fx(int32_t u, int64_t a, int32_t w, int num, int den)
{
    /* |a| <= 64 * 2^31 = 2^37, w < 2^17, num <= 16: the product stays below 2^58 */
    int64_t delta = grid_div_round(-a * (int64_t)w * (int64_t)num, (int64_t)den * 65536);
    return grid_sat32((int64_t)u + delta);
}

#define GK(name) name##_fx
#define GT int32_t
#define GA int64_t
#define GW int32_t
#define GDIV(a, d) grid_div_round((a), (int64_t)(d))
#define GSTORE(a) grid_sat32(a)
#define GINVALID(v) ((v) == PDE_GRID_FX_INVALID)
#define GRELAX(u, a, w, num, den) relax_fx((u), (a), (w), (num), (den))
#define GFX 1
#include "grid_kern.inc"

static bool grid_fx_ok(const pde_grid_fx *g)
{
    return g != NULL && g->data != NULL && g->label != NULL && g->width >= 1 &&
           g->height >= 1 && g->step >= 1 &&
           (int64_t)g->stride >= (int64_t)(g->width - 1) * g->step + 1 &&
           g->label_stride >= g->width;
}

/* ---- smoothing ---------------------------------------------------------------------------- */

size_t pde_grid_smooth_fx_workspace_size(int width)
{
    if (width < 1) {
        return 0;
    }
    size_t rw = (size_t)width + 4u;
    return pde_align_up(5u * rw * sizeof(int32_t)) + pde_align_up(5u * rw);
}

int pde_grid_smooth_fx(const pde_grid_fx *g, int op, int32_t omega_q16, int steps, void *work,
                       size_t work_bytes)
{
    if (!grid_fx_ok(g) || steps < 0 || omega_q16 < 1 ||
        (op != PDE_GRID_HARMONIC && op != PDE_GRID_BIHARMONIC) ||
        (op == PDE_GRID_BIHARMONIC && omega_q16 >= 40960) ||
        (op == PDE_GRID_HARMONIC && omega_q16 > 65536)) {
        return PDE_EINVAL;
    }
    size_t need = pde_grid_smooth_fx_workspace_size(g->width);
    if (work == NULL || work_bytes < need) {
        return PDE_ENOSPC;
    }
    int y0, y1;
    int err = smooth_check_fx(g->data, g->stride, g->step, g->label, g->label_stride,
                              g->width, g->height, &y0, &y1);
    if (err) {
        return err;
    }
    if (y0 > y1 || steps == 0) {
        return 0;
    }
    size_t rw = (size_t)g->width + 4u;
    int32_t *rv = (int32_t *)work;
    uint8_t *rl = (uint8_t *)work + pde_align_up(5u * rw * sizeof(int32_t));
    smooth_grid_fx(g->data, g->stride, g->step, g->label, g->label_stride, g->width,
                   g->height, op, omega_q16, steps, y0, y1, rv, rl);
    return 0;
}

/* ---- the hierarchy (either type) ----------------------------------------------------------- */


size_t pde_grid_mg_workspace_size(const uint8_t *label, int width, int height, int label_stride,
                                  int op, int type, int transfer)
{
    if (!grid_mg_args_ok(label, width, height, label_stride, op, type, transfer)) {
        return 0;
    }
    grid_scan s;
    grid_plan pl;
    int err = scan_fx(NULL, 0, 1, label, label_stride, width, height, false, &s);
    if (err || s.n_unknown == 0) {
        return 0;
    }
    err = pde_grid__plan_make(&s, op, type, grid_transfer(op, transfer), 0, &pl);
    if (err) {
        return 0;
    }
    return pl.bytes;
}

int pde_grid_mg_init_fx(const uint8_t *label, int width, int height, int label_stride, int op,
                        int transfer, void *work, size_t work_bytes, pde_grid_mg **mg)
{
    int err = mg_begin_fx(label, width, height, label_stride, op, PDE_GRID_FX, transfer, work,
                          work_bytes, mg);
    if (err) {
        return err;
    }
    err = build_fx(*mg);
    if (err) {
        *mg = NULL;
    }
    return err;
}

int pde_grid_mg_levels(const pde_grid_mg *mg)
{
    return mg != NULL ? mg->nlev : 0;
}

int pde_grid_mg_level(const pde_grid_mg *mg, int level, pde_grid_level *out)
{
    if (mg == NULL || out == NULL || level < 0 || level >= mg->nlev) {
        return PDE_EINVAL;
    }
    const grid_level *L = &mg->lev[level];
    out->x0 = L->ox;
    out->y0 = L->oy;
    out->width = L->w;
    out->height = L->h;
    out->stride = L->w;
    out->n_unknown = L->n;
    out->label = L->lab;
    out->e = L->e;
    out->f = L->f;
    out->res = L->res;
    return 0;
}

/* ---- the Q16.16 hierarchy kernels ------------------------------------------------------------ */

static bool mg_fx_ok(const pde_grid_mg *mg, int level, bool has_coarser)
{
    return mg != NULL && mg->type == PDE_GRID_FX && level >= 0 &&
           level < mg->nlev - (has_coarser ? 1 : 0);
}

int pde_grid_mg_smooth_fx(pde_grid_mg *mg, int level, int sweeps, bool backward)
{
    if (!mg_fx_ok(mg, level, false) || sweeps < 0) {
        return PDE_EINVAL;
    }
    smooth_level_fx(mg, level, sweeps, backward);
    return 0;
}

int pde_grid_mg_residual_fx(pde_grid_mg *mg, int level)
{
    if (!mg_fx_ok(mg, level, false)) {
        return PDE_EINVAL;
    }
    grid_level *L = &mg->lev[level];
    resid_level_fx(mg, level, (int32_t *)L->res, (const int32_t *)L->e, (const int32_t *)L->f);
    return 0;
}

int pde_grid_mg_restrict_fx(pde_grid_mg *mg, int level)
{
    if (!mg_fx_ok(mg, level, true)) {
        return PDE_EINVAL;
    }
    restrict_level_fx(&mg->lev[level], &mg->lev[level + 1], mg->prolong == PDE_GRID_CUBIC);
    return 0;
}

int pde_grid_mg_prolong_fx(pde_grid_mg *mg, int level)
{
    if (!mg_fx_ok(mg, level, true)) {
        return PDE_EINVAL;
    }
    prolong_level_fx(&mg->lev[level], &mg->lev[level + 1], mg->prolong == PDE_GRID_CUBIC);
    return 0;
}
