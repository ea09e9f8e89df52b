/*
 * The grid module's kernels, written once and instantiated twice: by grid.c for
 * pde_real and by grid_fx.c for Q16.16 (the kissfft idiom). The includer defines:
 *   GK(name)       the instance's name for `name`
 *   GT, GA         element and accumulator types (pde_real, pde_real / int32_t, int64_t)
 *   GW             the smoothing weight's type
 *   GFX            1 for the fixed-point instance, else 0
 *   GDIV(a, d)     a / d for an integer d > 0 (fixed point: rounded to nearest)
 *   GSTORE(a)      an accumulator as an element (fixed point: saturated)
 *   GINVALID(v)    v marks an invalid sample (NaN / PDE_GRID_FX_INVALID)
 *   GRELAX(u, a, w, num, den)  u - w a num / den
 * Coarse stencil entries are stored in units of 2^-U (grid_level.units): U = 0 for
 * pde_real (true values), U >= 18 for Q16.16 (grid_units_fx). Everything is static.
 */

/* 2^k as an accumulator (k may be negative for pde_real only) */
static GA GK(pow2)(int k)
{
#if GFX
    return (GA)1 << k;
#else
    GA r = 1;
    for (; k > 0; k--) {
        r *= (GA)2;
    }
    for (; k < 0; k++) {
        r *= (GA)0.5;
    }
    return r;
#endif
}

/* a value in stencil-product units (2^-U) from element units, and back */
static inline GA GK(up)(GA x, const grid_level *L)
{
#if GFX
    return x * ((GA)1 << L->units);
#else
    (void)L;
    return x;
#endif
}
static inline GA GK(down)(GA x, const grid_level *L)
{
#if GFX
    return grid_div_round(x, (GA)1 << L->units);
#else
    (void)L;
    return x;
#endif
}
static inline GA GK(sdiv)(GA a, GA s)
{
#if GFX
    return grid_div_round(a, s);
#else
    return a / s;
#endif
}

/* ---- the operators at one sample --------------------------------------------------------
 * v and l point at the centre sample's value and label; both arrays share one layout,
 * described by the row offsets r. Values of OUTSIDE samples are never read. */

/* the complete 13-point stencil (every sample within distance 2 active) */
static inline GA GK(bih_full)(const GT *v, grid_rows r)
{
    GA n = (GA)v[-1] + (GA)v[1] + (GA)v[r.m1] + (GA)v[r.p1];
    GA d = (GA)v[r.m1 - 1] + (GA)v[r.m1 + 1] + (GA)v[r.p1 - 1] + (GA)v[r.p1 + 1];
    GA q = (GA)v[-2] + (GA)v[2] + (GA)v[r.m2] + (GA)v[r.p2];
    return (GA)20 * (GA)v[0] - (GA)8 * n + (GA)2 * d + q;
}

/* the 5-point Laplacian (every 4-neighbour active) */
static inline GA GK(harm_full)(const GT *v, grid_rows r)
{
    return (GA)4 * (GA)v[0] - ((GA)v[-1] + (GA)v[1] + (GA)v[r.m1] + (GA)v[r.p1]);
}

/* A = L^T L with missing neighbours dropped. *diag = A_ii, *gersh = G_i (header). */
static GA GK(bih_gen)(const GT *v, const uint8_t *l, grid_rows r, int *diag, int *gersh)
{
    const ptrdiff_t nb[4] = { -1, 1, r.m1, r.p1 };
    const ptrdiff_t nn[4][4] = {
        { -2, 0, r.m1 - 1, r.p1 - 1 },
        { 0, 2, r.m1 + 1, r.p1 + 1 },
        { r.m1 - 1, r.m1 + 1, r.m2, 0 },
        { r.p1 - 1, r.p1 + 1, 0, r.p2 }
    };
    int deg0 = 0;
    GA s0 = 0;
    for (int k = 0; k < 4; k++) {
        if (GL_ACTIVE(l[nb[k]])) {
            deg0++;
            s0 += (GA)v[nb[k]];
        }
    }
    GA acc = (GA)deg0 * ((GA)deg0 * (GA)v[0] - s0);
    int g = 2 * deg0 * deg0;
    for (int k = 0; k < 4; k++) {
        ptrdiff_t p = nb[k];
        if (!GL_ACTIVE(l[p])) {
            continue;
        }
        int dk = 0;
        GA sk = 0;
        for (int m = 0; m < 4; m++) {
            ptrdiff_t q = nn[k][m];
            if (GL_ACTIVE(l[q])) {
                dk++;
                sk += (GA)v[q];
            }
        }
        acc -= (GA)dk * (GA)v[p] - sk;
        g += 2 * dk;
    }
    *diag = deg0 * deg0 + deg0;
    *gersh = g;
    return acc;
}

/* L with missing neighbours dropped; *diag = deg_i. */
static GA GK(harm_gen)(const GT *v, const uint8_t *l, grid_rows r, int *diag)
{
    const ptrdiff_t nb[4] = { -1, 1, r.m1, r.p1 };
    int deg = 0;
    GA s = 0;
    for (int k = 0; k < 4; k++) {
        if (GL_ACTIVE(l[nb[k]])) {
            deg++;
            s += (GA)v[nb[k]];
        }
    }
    *diag = deg;
    return (GA)deg * (GA)v[0] - s;
}

/* True when every sample the op's full stencil reads is active. */
static inline bool GK(is_full)(int op, const uint8_t *l, grid_rows r)
{
    bool n4 = GL_ACTIVE(l[-1]) && GL_ACTIVE(l[1]) && GL_ACTIVE(l[r.m1]) && GL_ACTIVE(l[r.p1]);
    if (op == PDE_GRID_HARMONIC || !n4) {
        return n4;
    }
    return GL_ACTIVE(l[r.m1 - 1]) && GL_ACTIVE(l[r.m1 + 1]) && GL_ACTIVE(l[r.p1 - 1]) &&
           GL_ACTIVE(l[r.p1 + 1]) && GL_ACTIVE(l[-2]) && GL_ACTIVE(l[2]) &&
           GL_ACTIVE(l[r.m2]) && GL_ACTIVE(l[r.p2]);
}

/* (A v) at one level-0 unknown off the fast path; *diag = A_ii. */
static inline GA GK(apply_gen)(int op, const GT *v, const uint8_t *l, grid_rows r, int *diag)
{
    int g;
    return op == PDE_GRID_BIHARMONIC ? GK(bih_gen)(v, l, r, diag, &g)
                                     : GK(harm_gen)(v, l, r, diag);
}

/* ---- level 0: the operator itself, over runs ------------------------------------------------ */

/* Gauss-Seidel over one run; backward: from its end. */
static void GK(gs_run)(int op, GT *e, const GT *f, const uint8_t *lab, ptrdiff_t off, int len,
                       unsigned flags, ptrdiff_t s, bool backward)
{
    grid_rows r = grid_rows_uniform(s);
    ptrdiff_t o = backward ? off + len - 1 : off;
    ptrdiff_t inc = backward ? -1 : 1;
    if ((flags & GL_GENERIC) == 0u) {
        /* the neighbour updated just before (o - inc) is added last: Gauss-Seidel is
         * latency-bound on that dependency, so everything else is summed first */
        if (op == PDE_GRID_BIHARMONIC) {
            for (int k = 0; k < len; k++, o += inc) {
                const GT *v = e + o;
                GA n = (GA)v[inc] + (GA)v[-s] + (GA)v[s];
                GA d = (GA)v[-s - 1] + (GA)v[-s + 1] + (GA)v[s - 1] + (GA)v[s + 1];
                GA q = (GA)v[-2] + (GA)v[2] + (GA)v[-2 * s] + (GA)v[2 * s];
                GA part = (GA)f[o] + (GA)8 * n - (GA)2 * d - q;
#if GFX
                e[o] = GSTORE(GDIV(part + (GA)8 * (GA)v[-inc], 20));
#else
                e[o] = part * (GA)0.05 + (GA)0.4 * v[-inc];
#endif
            }
        } else {
            for (int k = 0; k < len; k++, o += inc) {
                const GT *v = e + o;
                GA part = (GA)f[o] + (GA)v[inc] + (GA)v[-s] + (GA)v[s];
#if GFX
                e[o] = GSTORE(GDIV(part + (GA)v[-inc], 4));
#else
                e[o] = part * (GA)0.25 + (GA)0.25 * v[-inc];
#endif
            }
        }
        return;
    }
    for (int k = 0; k < len; k++, o += inc) {
        int diag;
        GA a = GK(apply_gen)(op, e + o, lab + o, r, &diag);
        if (diag > 0) {
            e[o] = GSTORE((GA)e[o] + GDIV((GA)f[o] - a, diag));
        }
    }
}

/* out = f - A v over one run (f may be NULL: out = -A v). */
static void GK(resid_run)(int op, GT *out, const GT *v, const GT *f, const uint8_t *lab,
                          ptrdiff_t off, int len, unsigned flags, ptrdiff_t s)
{
    grid_rows r = grid_rows_uniform(s);
    for (ptrdiff_t o = off; o < off + len; o++) {
        GA a;
        if ((flags & GL_GENERIC) == 0u) {
            a = op == PDE_GRID_BIHARMONIC ? GK(bih_full)(v + o, r) : GK(harm_full)(v + o, r);
        } else {
            int diag;
            a = GK(apply_gen)(op, v + o, lab + o, r, &diag);
        }
        out[o] = GSTORE((f != NULL ? (GA)f[o] : (GA)0) - a);
    }
}

/* ---- coarse levels: stored rows (GL_GENERIC) or the 13-point scaled by 4^-level ----------- */

#define GK_NSMAX ((2 * GRID_RMAX + 1) * (2 * GRID_RMAX + 1))

/* A stored row, at element offset idx[o] of the level's rows: [0] the count m of the
 * other entries, [1] the diagonal, [2] its reciprocal (pde_real only), [3] and [4] the
 * entries of the left and right neighbours (o - 1, o + 1: Gauss-Seidel adds the one it
 * just updated last), [5, 5 + m) the other nonzero entries, then m bytes: each one's
 * index into the level's stencil offsets (grid_level.d). */
#define GK_ROW_HEAD 5
static inline size_t GK(row_elems)(int m)
{
    return GK_ROW_HEAD + (size_t)m + ((size_t)m + sizeof(GT) - 1u) / sizeof(GT);
}

static inline const GT *GK(row_at)(const grid_level *L, ptrdiff_t o)
{
    return (const GT *)L->stc + L->idx[o];
}

/* sum of the other entries (not the diagonal, not o -+ 1) times v around o */
static inline GA GK(row_off)(const GT *row, const GT *v, ptrdiff_t o, const ptrdiff_t *d)
{
    int m = (int)row[0];
    const GT *val = row + GK_ROW_HEAD;
    const uint8_t *ti = (const uint8_t *)(row + GK_ROW_HEAD + m);
    GA acc = 0;
    for (int k = 0; k < m; k++) {
        acc += (GA)val[k] * (GA)v[o + d[ti[k]]];
    }
    return acc;
}

/* harmonic regular rows: the 3 x 3 stencil's neighbours times v, without o -+ inc */
static inline GA GK(pure_nb)(const GT *S, const GT *v, ptrdiff_t s, ptrdiff_t inc)
{
    return (GA)S[0] * (GA)v[-s - 1] + (GA)S[1] * (GA)v[-s] + (GA)S[2] * (GA)v[-s + 1] +
           (GA)S[6] * (GA)v[s - 1] + (GA)S[7] * (GA)v[s] + (GA)S[8] * (GA)v[s + 1] +
           (GA)S[inc > 0 ? 5 : 3] * (GA)v[inc];
}

static void GK(coarse_smooth)(const grid_level *L, int level, bool backward)
{
    const ptrdiff_t *d = L->d;
    GT *e = (GT *)L->e;
    const GT *f = (const GT *)L->f;
    ptrdiff_t s = L->w;
    GA p4 = (GA)((int64_t)1 << (2 * level));
    for (int ri0 = 0; ri0 < L->nruns; ri0++) {
        int ri = backward ? L->nruns - 1 - ri0 : ri0;
        int len = GRUN_LEN(L->runs[ri]);
        ptrdiff_t o = L->runs[ri].off + (backward ? len - 1 : 0);
        ptrdiff_t inc = backward ? -1 : 1;
        if (GRUN_FLAGS(L->runs[ri]) & GL_GENERIC) {
            for (int q = 0; q < len; q++, o += inc) {
                const GT *row = GK(row_at)(L, o);
                GA acc = GK(up)((GA)f[o], L) - GK(row_off)(row, e, o, d) -
                         (GA)row[backward ? 3 : 4] * (GA)e[o + inc];
                acc -= (GA)row[backward ? 4 : 3] * (GA)e[o - inc];
#if GFX
                e[o] = GSTORE(GK(sdiv)(acc, (GA)row[1]));
#else
                e[o] = acc * row[2];
#endif
            }
            continue;
        }
        if (L->pure != NULL) {
            const GT *S = (const GT *)L->pure;
#if !GFX
            GA rc = (GA)1 / (GA)S[4];
#endif
            for (int q = 0; q < len; q++, o += inc) {
                const GT *v = e + o;
                GA acc = GK(up)((GA)f[o], L) - GK(pure_nb)(S, v, s, inc) -
                         (GA)S[inc > 0 ? 3 : 5] * (GA)v[-inc];
#if GFX
                e[o] = GSTORE(GK(sdiv)(acc, (GA)S[4]));
#else
                e[o] = acc * rc;
#endif
            }
            continue;
        }
        for (int q = 0; q < len; q++, o += inc) {
            const GT *v = e + o;
            GA n = (GA)v[inc] + (GA)v[-s] + (GA)v[s];
            GA dg = (GA)v[-s - 1] + (GA)v[-s + 1] + (GA)v[s - 1] + (GA)v[s + 1];
            GA qq = (GA)v[-2] + (GA)v[2] + (GA)v[-2 * s] + (GA)v[2 * s];
            GA part = (GA)f[o] * p4 + (GA)8 * n - (GA)2 * dg - qq;
#if GFX
            e[o] = GSTORE(GDIV(part + (GA)8 * (GA)v[-inc], 20));
#else
            e[o] = part * (GA)0.05 + (GA)0.4 * v[-inc];
#endif
        }
    }
}

/* (A v) at unknown o of level `level`, in that level's stencil units */
static GA GK(apply_u)(const pde_grid_mg *mg, int level, const GT *v, ptrdiff_t o)
{
    const grid_level *L = &mg->lev[level];
    grid_rows r = grid_rows_uniform(L->w);
    if (level == 0) {
        if ((L->lab[o] & GL_GENERIC) == 0u) {
            return mg->op == PDE_GRID_BIHARMONIC ? GK(bih_full)(v + o, r) : GK(harm_full)(v + o, r);
        }
        int diag;
        return GK(apply_gen)(mg->op, v + o, L->lab + o, r, &diag);
    }
    if (L->lab[o] & GL_GENERIC) {
        const GT *row = GK(row_at)(L, o);
        return (GA)row[1] * (GA)v[o] + (GA)row[3] * (GA)v[o - 1] + (GA)row[4] * (GA)v[o + 1] +
               GK(row_off)(row, v, o, L->d);
    }
    if (L->pure != NULL) {
        const GT *S = (const GT *)L->pure;
        return (GA)S[4] * (GA)v[o] + (GA)S[3] * (GA)v[o - 1] + GK(pure_nb)(S, v + o, L->w, 1);
    }
    return GK(pow2)(L->units - 2 * level) * GK(bih_full)(v + o, r);
}

/* out = f - A v at a coarse level (f may be NULL) */
static void GK(coarse_resid)(const pde_grid_mg *mg, int level, GT *out, const GT *v, const GT *f)
{
    const grid_level *L = &mg->lev[level];
    grid_rows r = grid_rows_uniform(L->w);
    const ptrdiff_t *d = L->d;
    GA p4 = (GA)((int64_t)1 << (2 * level));
    for (int ri = 0; ri < L->nruns; ri++) {
        int len = GRUN_LEN(L->runs[ri]);
        ptrdiff_t o = L->runs[ri].off;
        bool stored = (GRUN_FLAGS(L->runs[ri]) & GL_GENERIC) != 0u;
        for (int q = 0; q < len; q++, o++) {
            GA fo = f != NULL ? (GA)f[o] : (GA)0;
            if (stored) {
                const GT *row = GK(row_at)(L, o);
                GA acc = GK(up)(fo, L) - (GA)row[1] * (GA)v[o] - (GA)row[3] * (GA)v[o - 1] -
                         (GA)row[4] * (GA)v[o + 1] - GK(row_off)(row, v, o, d);
                out[o] = GSTORE(GK(down)(acc, L));
            } else if (L->pure != NULL) {
                const GT *S = (const GT *)L->pure;
                GA acc = GK(up)(fo, L) - (GA)S[4] * (GA)v[o] - (GA)S[3] * (GA)v[o - 1] -
                         GK(pure_nb)(S, v + o, L->w, 1);
                out[o] = GSTORE(GK(down)(acc, L));
            } else {
                out[o] = GSTORE(GDIV(fo * p4 - GK(bih_full)(v + o, r), 1 << (2 * level)));
            }
        }
    }
    (void)mg;
}

static void GK(smooth_level)(const pde_grid_mg *mg, int level, int sweeps, bool backward)
{
    const grid_level *L = &mg->lev[level];
    GT *e = (GT *)L->e;
    const GT *f = (const GT *)L->f;
    for (int sw = 0; sw < sweeps; sw++) {
        if (level > 0) {
            GK(coarse_smooth)(L, level, backward);
        } else if (!backward) {
            for (int ri = 0; ri < L->nruns; ri++) {
                GK(gs_run)(mg->op, e, f, L->lab, L->runs[ri].off, GRUN_LEN(L->runs[ri]),
                           GRUN_FLAGS(L->runs[ri]), L->w, false);
            }
        } else {
            for (int ri = L->nruns - 1; ri >= 0; ri--) {
                GK(gs_run)(mg->op, e, f, L->lab, L->runs[ri].off, GRUN_LEN(L->runs[ri]),
                           GRUN_FLAGS(L->runs[ri]), L->w, true);
            }
        }
    }
}

static void GK(resid_level)(const pde_grid_mg *mg, int level, GT *out, const GT *v,
                            const GT *f)
{
    const grid_level *L = &mg->lev[level];
    if (level > 0) {
        GK(coarse_resid)(mg, level, out, v, f);
        return;
    }
    for (int ri = 0; ri < L->nruns; ri++) {
        GK(resid_run)(mg->op, out, v, f, L->lab, L->runs[ri].off, GRUN_LEN(L->runs[ri]),
                      GRUN_FLAGS(L->runs[ri]), L->w);
    }
}

/* transfer taps in sixteenths: cubic (-1 9 16 9 -1 at -3 -1 0 1 3), linear (8 16 8) */
static const int GK(tap_cubic_d)[5] = { -3, -1, 0, 1, 3 };
static const int GK(tap_cubic_w)[5] = { -1, 9, 16, 9, -1 };
static const int GK(tap_lin_d)[3] = { -1, 0, 1 };
static const int GK(tap_lin_w)[3] = { 8, 16, 8 };

/* ---- building the coarse operators ---------------------------------------------------------
 * Harmonic: Galerkin, A_c = P^T A P, every coarse row stored.
 * Biharmonic: the energy partition. A_l = B_l + 4^-l sum over interior sites K of
 * L_K^T L_K, where a site is interior when it and its 4 neighbours are unknowns and (above
 * level 0) the 9 finer sites under it are interior. The next level keeps the part of the
 * interior sum that its own interior sites cover, with bilinear hat weights alpha_K, as
 * 4^-(l+1) L_M^T L_M; the rest, B_l + sum (1 - alpha_K) 4^-l L_K^T L_K, goes through
 * P^T . P exactly. Every term is a weighted square, so each level is symmetric positive
 * definite; deep inside it is the 13-point scaled by 4^-l (which Gauss-Seidel smooths
 * well), next to the boundary it is exact Galerkin (which sees the boundary where it is,
 * not where the coarse grid would put it). Rows that differ from 4^-l x 13-point are
 * stored (GL_GENERIC at coarse levels). */

/* P(a, J) in 1/256 for fine unknown a at window (fi, fj) and coarse offset oc */
static int GK(pw_at)(const grid_level *F, const grid_level *C, int prolong, int fi, int fj,
                     ptrdiff_t oc, int dx, int dy)
{
    if (!(F->lab[grid_off(F, fi, fj)] & GL_FREET)) {
        return grid_pw(prolong, dx) * grid_pw(prolong, dy);
    }
    int32_t co[16];
    int cw[16];
    int nw = pde_grid__pweights(F, C, prolong, F->ox + fi, F->oy + fj, co, cw);
    for (int t = 0; t < nw; t++) {
        if (co[t] == oc) {
            return cw[t];
        }
    }
    return 0;
}

/* Interior sites of level l + 1, hat weights alpha (in quarters, in F->f), B-nonzero rows
 * of level l, stored rows of level l + 1. */
static void GK(classify)(pde_grid_mg *mg, int l)
{
    grid_level *F = &mg->lev[l], *C = &mg->lev[l + 1];
    ptrdiff_t fs = F->w, cs = C->w;
    GT *alpha = (GT *)F->f;
    int rp = grid_prolong_radius(mg->prolong);
    for (int j = GRID_PAD; j < C->h - GRID_PAD; j++) {
        for (int i = GRID_PAD; i < C->w - GRID_PAD; i++) {
            uint8_t *lc = C->lab + grid_off(C, i, j);
            if (!GL_UNKNOWN(*lc)) {
                continue;
            }
            if (!mg->ep) {
                /* harmonic: regular when every finer node the Galerkin row reads is a
                 * regular unknown and every coarse node it writes is an unknown */
                int reach = rp + F->rad;
                bool reg = true;
                const uint8_t *lf0 = F->lab + grid_off(F, 2 * (C->ox + i) - F->ox, 2 * (C->oy + j) - F->oy);
                for (int b = -reach; b <= reach && reg; b++) {
                    for (int a = -reach; a <= reach; a++) {
                        if (!(lf0[b * fs + a] & GL_INT) || (lf0[b * fs + a] & GL_FREET)) {
                            reg = false;
                            break;
                        }
                    }
                }
                for (int b = -C->rad; b <= C->rad && reg; b++) {
                    for (int a = -C->rad; a <= C->rad; a++) {
                        if (!GL_UNKNOWN(lc[b * cs + a])) {
                            reg = false;
                            break;
                        }
                    }
                }
                *lc |= reg ? GL_INT : GL_GENERIC;
                continue;
            }
            if (!(GL_UNKNOWN(lc[-1]) && GL_UNKNOWN(lc[1]) && GL_UNKNOWN(lc[-cs]) &&
                  GL_UNKNOWN(lc[cs]))) {
                continue;
            }
            const uint8_t *lf = F->lab + grid_off(F, 2 * (C->ox + i) - F->ox, 2 * (C->oy + j) - F->oy);
            bool in = true;
            for (int b = -1; b <= 1 && in; b++) {
                for (int a = -1; a <= 1; a++) {
                    if (!(lf[b * fs + a] & GL_INT)) {
                        in = false;
                        break;
                    }
                }
            }
            if (in) {
                *lc |= GL_INT;
                GT *al = alpha + (lf - F->lab);
                for (int b = -1; b <= 1; b++) {
                    for (int a = -1; a <= 1; a++) {
                        al[b * fs + a] = (GT)(al[b * fs + a] + (GT)((2 - (a < 0 ? -a : a)) * (2 - (b < 0 ? -b : b))));
                    }
                }
            }
        }
    }
    if (!mg->ep) {
        return;
    }
    const ptrdiff_t n5[5] = { 0, -1, 1, -fs, fs };
    for (int j = GRID_PAD; j < F->h - GRID_PAD; j++) {
        for (int i = GRID_PAD; i < F->w - GRID_PAD; i++) {
            ptrdiff_t o = grid_off(F, i, j);
            uint8_t *lf = F->lab + o;
            if (!GL_UNKNOWN(*lf)) {
                continue;
            }
            bool zero = (*lf & GL_GENERIC) == 0u;
            for (int t = 0; t < 5 && zero; t++) {
                zero = (lf[n5[t]] & GL_INT) && alpha[o + n5[t]] == (GT)4;
            }
            if (!zero) {
                *lf |= GL_BNZ;
            }
        }
    }
    for (int j = GRID_PAD; j < C->h - GRID_PAD; j++) {
        for (int i = GRID_PAD; i < C->w - GRID_PAD; i++) {
            uint8_t *lc = C->lab + grid_off(C, i, j);
            if (!GL_UNKNOWN(*lc)) {
                continue;
            }
            bool stored = !((lc[0] & GL_INT) && (lc[-1] & GL_INT) && (lc[1] & GL_INT) &&
                            (lc[-cs] & GL_INT) && (lc[cs] & GL_INT));
            const uint8_t *lf = F->lab + grid_off(F, 2 * (C->ox + i) - F->ox, 2 * (C->oy + j) - F->oy);
            for (int b = -rp; b <= rp && !stored; b++) {
                for (int a = -rp; a <= rp; a++) {
                    if (lf[b * fs + a] & (GL_BNZ | GL_FREET)) {
                        stored = true;
                        break;
                    }
                }
            }
            if (stored) {
                *lc |= GL_GENERIC;
            }
        }
    }
}

/* w = 4 B v on the (2 wr + 1)^2 patch wp around fine window sample (fi, fj) of level l
 * (biharmonic; v = P e_J, in F->e, is nonzero only within rp of it). B is symmetric, so
 * w is summed by columns, w = 4 sum_k v_k B e_k with each column read as its row: about
 * (2 rp + 1)^2 rows instead of the (2 wr + 1)^2 a product row by row would read. The
 * columns of A: the level's stored rows, the 13-point (x 4^-l above level 0), or at a
 * level-0 unknown next to OUTSIDE, L^T (L e_k) with the missing neighbours dropped; the
 * interior sites' share is taken off through (L v)_K. wp is exact only where B has a row
 * (GL_BNZ unknowns inside the window): the caller keeps those cells alone. */
static void GK(bpatch)(const pde_grid_mg *mg, int l, const GT *v, const GT *alpha, int fi,
                       int fj, int rp, int wr, GA *wp)
{
    const grid_level *F = &mg->lev[l];
    ptrdiff_t fs = F->w, wn = 2 * wr + 1;
    for (ptrdiff_t t = 0; t < wn * wn; t++) {
        wp[t] = 0;
    }
    GA *c0 = wp + wr * wn + wr;
    ptrdiff_t pd[GK_NSMAX];   /* the level's stencil offsets d[] in patch elements */
    int nd = 0;
    for (int dy = -F->rad; dy <= F->rad; dy++) {
        for (int dx = -F->rad; dx <= F->rad; dx++) {
            pd[nd++] = (ptrdiff_t)dy * wn + dx;
        }
    }
    GA kl = (GA)4 * GK(pow2)(F->units - 2 * l);   /* 4 x the 13-point's scale */
    const ptrdiff_t nb[4] = { -1, 1, -fs, fs }, pn[4] = { -1, 1, -wn, wn };
    for (int b = -rp; b <= rp; b++) {
        for (int a = -rp; a <= rp; a++) {
            ptrdiff_t o = grid_off(F, fi + a, fj + b);
            uint8_t lo = F->lab[o];
            if (!GL_UNKNOWN(lo) || v[o] == (GT)0) {
                continue;
            }
            GA *w0 = c0 + (ptrdiff_t)b * wn + a;
            if (l > 0 && (lo & GL_GENERIC)) {
                const GT *row = GK(row_at)(F, o);
                GA vk = (GA)4 * (GA)v[o];
                int m = (int)row[0];
                const GT *val = row + GK_ROW_HEAD;
                const uint8_t *ti = (const uint8_t *)(row + GK_ROW_HEAD + m);
                w0[0] += (GA)row[1] * vk;
                w0[-1] += (GA)row[3] * vk;
                w0[1] += (GA)row[4] * vk;
                for (int k = 0; k < m; k++) {
                    w0[pd[ti[k]]] += (GA)val[k] * vk;
                }
            } else if (l > 0 || !(lo & GL_GENERIC)) {
                GA sk = kl * (GA)v[o];
                GA s8 = (GA)8 * sk, s2 = (GA)2 * sk;
                w0[0] += (GA)20 * sk;
                w0[-1] -= s8;
                w0[1] -= s8;
                w0[-wn] -= s8;
                w0[wn] -= s8;
                w0[-wn - 1] += s2;
                w0[-wn + 1] += s2;
                w0[wn - 1] += s2;
                w0[wn + 1] += s2;
                w0[-2] += sk;
                w0[2] += sk;
                w0[-2 * wn] += sk;
                w0[2 * wn] += sk;
            } else {
                /* L e_k: deg_k at k, -1 at its active neighbours m; then L^T of that */
                GA vk = (GA)4 * (GA)v[o];
                int dk = 0;
                for (int q = 0; q < 4; q++) {
                    dk += GL_ACTIVE(F->lab[o + nb[q]]) ? 1 : 0;
                }
                for (int q = -1; q < 4; q++) {
                    ptrdiff_t mo = q < 0 ? o : o + nb[q];
                    if (q >= 0 && !GL_ACTIVE(F->lab[mo])) {
                        continue;
                    }
                    GA cm = q < 0 ? (GA)dk * vk : -vk;
                    GA *wm = q < 0 ? w0 : w0 + pn[q];
                    int dm = 0;
                    for (int r = 0; r < 4; r++) {
                        if (GL_ACTIVE(F->lab[mo + nb[r]])) {
                            dm++;
                            wm[pn[r]] -= cm;
                        }
                    }
                    wm[0] += (GA)dm * cm;
                }
            }
        }
    }
    /* the interior sites' share: 4^-l alpha_K L_K^T (L v)_K, where L v can be nonzero */
    GA kint = GK(pow2)(F->units - 2 * l);
    for (int b = -rp - 1; b <= rp + 1; b++) {
        for (int a = -rp - 1; a <= rp + 1; a++) {
            ptrdiff_t K = grid_off(F, fi + a, fj + b);
            if (!(F->lab[K] & GL_INT) || alpha[K] == (GT)0) {
                continue;
            }
            GA lk = GK(harm_full)(v + K, grid_rows_uniform(fs));
            if (lk == 0) {
                continue;
            }
            GA sk = kint * (GA)alpha[K] * lk;
            GA *wk = c0 + (ptrdiff_t)b * wn + a;
            wk[0] -= (GA)4 * sk;
            wk[-1] += sk;
            wk[1] += sk;
            wk[-wn] += sk;
            wk[wn] += sk;
        }
    }
}

/* The stored rows of level l + 1 (classify first). For each stored row J: v = P e_J in
 * sixteenths squared (integers), w = B_l v (4x, in units 2^-(U_l + 10)) on a patch around
 * 2J, row = P^T w (units 2^-(U_l + 18)) plus J's interior sites, then stored in units
 * 2^-U_{l+1}. v lives in F->e (zero outside), w on the stack. Biharmonic: w by columns
 * (bpatch), P^T w through the transfer's nonzero taps; harmonic: w row by row. */
static size_t GK(galerkin)(pde_grid_mg *mg, int l)
{
    size_t used = 0;
    grid_level *F = &mg->lev[l], *C = &mg->lev[l + 1];
    int rp = grid_prolong_radius(mg->prolong);
    int rc = C->rad, nsc = grid_ns(rc), wr = rp + F->rad, wn = 2 * wr + 1;
    GT *v = (GT *)F->e;
    const GT *alpha = (const GT *)F->f;
    GT *stc = (GT *)C->stc;
    (void)nsc;
    GA wp[(2 * (3 + GRID_RMAX) + 1) * (2 * (3 + GRID_RMAX) + 1)];
    /* one-sided (GL_FREET) nodes of the patch: P^T through pde_grid__pweights instead */
    ptrdiff_t fro[(2 * (3 + GRID_RMAX) + 1) * (2 * (3 + GRID_RMAX) + 1)];
    GA frw[(2 * (3 + GRID_RMAX) + 1) * (2 * (3 + GRID_RMAX) + 1)];
    GA kc = mg->ep ? GK(pow2)(F->units + 16 - 2 * l) : (GA)0;         /* interior sites */
#if !GFX
    GA s18 = GK(pow2)(-18);
#endif
    int cubic = mg->prolong == PDE_GRID_CUBIC, nt = cubic ? 5 : 3;
    const int *td = cubic ? GK(tap_cubic_d) : GK(tap_lin_d);
    const int *tw = cubic ? GK(tap_cubic_w) : GK(tap_lin_w);
    for (int ri = 0; ri < C->nruns; ri++) {
        if (!(GRUN_FLAGS(C->runs[ri]) & GL_GENERIC)) {
            continue;
        }
        for (int q = 0; q < GRUN_LEN(C->runs[ri]); q++) {
            ptrdiff_t oc = C->runs[ri].off + q;
            int ci = (int)(oc % C->w), cj = (int)(oc / C->w);
            int fi = 2 * (C->ox + ci) - F->ox, fj = 2 * (C->oy + cj) - F->oy;
            for (int b = -rp; b <= rp; b++) {
                for (int a = -rp; a <= rp; a++) {
                    ptrdiff_t o = grid_off(F, fi + a, fj + b);
                    if (GL_UNKNOWN(F->lab[o])) {
                        v[o] = (GT)GK(pw_at)(F, C, mg->prolong, fi + a, fj + b, oc, a, b);
                    }
                }
            }
            int nfr = 0;
            if (mg->ep) {
                GK(bpatch)(mg, l, v, alpha, fi, fj, rp, wr, wp);
            }
            for (int b = -wr; b <= wr; b++) {
                for (int a = -wr; a <= wr; a++) {
                    GA wv = 0;
                    int ii = fi + a, jj = fj + b;
                    if (ii >= 0 && ii < F->w && jj >= 0 && jj < F->h) {
                        uint8_t lo = F->lab[grid_off(F, ii, jj)];
                        if (mg->ep) {
                            wv = GL_UNKNOWN(lo) && (lo & GL_BNZ) ? wp[(b + wr) * wn + (a + wr)] : (GA)0;
                        } else if (GL_UNKNOWN(lo)) {
                            wv = (GA)4 * GK(apply_u)(mg, l, v, grid_off(F, ii, jj));
                        }
                    }
                    if (wv != 0 && (F->lab[grid_off(F, ii, jj)] & GL_FREET)) {
                        fro[nfr] = grid_off(F, ii, jj);
                        frw[nfr++] = wv;
                        wv = 0;
                    }
                    wp[(b + wr) * wn + (a + wr)] = wv;
                }
            }
            GT dense[GK_NSMAX];
            /* P^T w, separably: xs[row][di] = sum_a W(a) w[row][2 di + a] */
            GA xs[2 * (3 + GRID_RMAX) + 1][2 * GRID_RMAX + 1];
            for (int pb = -wr; pb <= wr; pb++) {
                const GA *wrow = wp + (pb + wr) * wn + wr;
                for (int di = -rc; di <= rc; di++) {
                    GA sx = 0;
                    for (int k = 0; k < nt; k++) {
                        int pa = 2 * di + td[k];
                        if (pa >= -wr && pa <= wr) {
                            sx += (GA)tw[k] * wrow[pa];
                        }
                    }
                    xs[pb + wr][di + rc] = sx;
                }
            }
            int t = 0;
            GA rowacc[GK_NSMAX];
            for (int dj = -rc; dj <= rc; dj++) {
                for (int di = -rc; di <= rc; di++, t++) {
                    GA sum = 0;
                    if (GL_UNKNOWN(C->lab[oc + (ptrdiff_t)dj * C->w + di])) {
                        for (int k = 0; k < nt; k++) {
                            int pb = 2 * dj + td[k];
                            if (pb >= -wr && pb <= wr) {
                                sum += (GA)tw[k] * xs[pb + wr][di + rc];
                            }
                        }
                    }
                    rowacc[t] = sum;
                }
            }
            /* interior sites M in N5(J): 4^-(l+1) L_M(J) L_M(I), at the I of N5(M) */
            for (int m = 0; mg->ep && m < 5; m++) {
                const int mx[5] = { 0, -1, 1, 0, 0 }, my[5] = { 0, 0, 0, -1, 1 };
                if (!(C->lab[oc + mx[m] + (ptrdiff_t)my[m] * C->w] & GL_INT)) {
                    continue;
                }
                for (int k = 0; k < 5; k++) {
                    int ex = mx[m] + mx[k], ey = my[m] + my[k];
                    rowacc[(ey + rc) * (2 * rc + 1) + ex + rc] +=
                        kc * (GA)((m == 0 ? 4 : -1) * (k == 0 ? 4 : -1));
                }
            }
            for (int q2 = 0; q2 < nfr; q2++) {
                int32_t co[16];
                int cw[16];
                int X = F->ox + (int)(fro[q2] % F->w), Y = F->oy + (int)(fro[q2] / F->w);
                int nw = pde_grid__pweights(F, C, mg->prolong, X, Y, co, cw);
                for (int t2 = 0; t2 < nw; t2++) {
                    int di = (int)(co[t2] % C->w) - ci, dj = (int)(co[t2] / C->w) - cj;
                    if (di < -rc || di > rc || dj < -rc || dj > rc || !GL_UNKNOWN(C->lab[co[t2]])) {
                        continue;
                    }
                    rowacc[(dj + rc) * (2 * rc + 1) + di + rc] += (GA)cw[t2] * frw[q2];
                }
            }
            for (t = 0; t < nsc; t++) {
#if GFX
                dense[t] = grid_sat32(grid_div_round(rowacc[t], (GA)1 << (F->units + 18 - C->units)));
#else
                dense[t] = rowacc[t] * s18;
#endif
            }
            /* compress: the diagonal, the left and right neighbours, the other nonzeros */
            GT *row = stc + used;
            int m = 0, cen = nsc / 2;
            for (int t2 = 0; t2 < nsc; t2++) {
                if (t2 != cen && t2 != cen - 1 && t2 != cen + 1 && dense[t2] != (GT)0) {
                    row[GK_ROW_HEAD + m++] = dense[t2];
                }
            }
            uint8_t *ti = (uint8_t *)(row + GK_ROW_HEAD + m);
            for (int t2 = 0, k2 = 0; t2 < nsc; t2++) {
                if (t2 != cen && t2 != cen - 1 && t2 != cen + 1 && dense[t2] != (GT)0) {
                    ti[k2++] = (uint8_t)t2;
                }
            }
            row[0] = (GT)m;
            row[1] = dense[cen];
#if GFX
            row[2] = 0;
#else
            row[2] = dense[cen] != (GT)0 ? (GT)1 / dense[cen] : (GT)0;
#endif
            row[3] = dense[cen - 1];
            row[4] = dense[cen + 1];
            C->idx[oc] = (int32_t)used;
            used += GK(row_elems)(m);
            for (int b = -rp; b <= rp; b++) {
                for (int a = -rp; a <= rp; a++) {
                    v[grid_off(F, fi + a, fj + b)] = 0;
                }
            }
        }
    }
    return used;
}

/* The harmonic level l + 1's regular stencil: P^T S_l P for the constant S_l (the
 * 5-point at level 0), in units 2^-U_{l+1}. */
static void GK(pure_harm)(pde_grid_mg *mg, int l)
{
    const grid_level *F = &mg->lev[l];
    grid_level *C = &mg->lev[l + 1];
    int rp = grid_prolong_radius(mg->prolong);
    GA sl[9];
    if (l == 0) {
        for (int t = 0; t < 9; t++) {
            sl[t] = (t == 4) ? (GA)4 : ((t == 1 || t == 3 || t == 5 || t == 7) ? (GA)-1 : (GA)0);
        }
    } else {
        for (int t = 0; t < 9; t++) {
            sl[t] = (GA)((const GT *)F->pure)[t];
        }
    }
    GT *out = (GT *)C->pure;
    for (int dj = -1; dj <= 1; dj++) {
        for (int di = -1; di <= 1; di++) {
            GA sum = 0;  /* units 2^-(U_l + 16) */
            for (int y = -rp; y <= rp; y++) {
                for (int x = -rp; x <= rp; x++) {
                    GA wxy = (GA)(grid_pw(mg->prolong, x) * grid_pw(mg->prolong, y));
                    if (wxy == 0) {
                        continue;
                    }
                    for (int ty = -1; ty <= 1; ty++) {
                        for (int tx = -1; tx <= 1; tx++) {
                            int ux = x + tx - 2 * di, uy = y + ty - 2 * dj;
                            if (ux < -rp || ux > rp || uy < -rp || uy > rp) {
                                continue;
                            }
                            sum += wxy * sl[(ty + 1) * 3 + tx + 1] *
                                   (GA)(grid_pw(mg->prolong, ux) * grid_pw(mg->prolong, uy));
                        }
                    }
                }
            }
#if GFX
            int sh = F->units + 16 - C->units;
            out[(dj + 1) * 3 + di + 1] = grid_sat32(sh >= 0 ? grid_div_round(sum, (GA)1 << sh) : sum * ((GA)1 << -sh));
#else
            out[(dj + 1) * 3 + di + 1] = sum * GK(pow2)(-16);
#endif
        }
    }
}

/* Builds the coarse levels after pde_grid__build0. Returns 0 or PDE_ENOSPC. */
static int GK(build)(pde_grid_mg *mg)
{
    for (int l = 0; l + 1 < mg->nlev; l++) {
        grid_level *F = &mg->lev[l], *C = &mg->lev[l + 1];
        if (!mg->ep) {
            C->pure = pde_grid__pool(mg, 9u * sizeof(GT));
            if (C->pure == NULL) {
                return PDE_ENOSPC;
            }
            GK(pure_harm)(mg, l);
        }
        GK(classify)(mg, l);
        pde_grid__make_runs(C);
        int nexp = pde_grid__index(C, C->idx, GL_GENERIC);
        C->nexp = nexp;
        size_t bound = (size_t)nexp * GK(row_elems)(grid_ns(C->rad) - 1) * sizeof(GT);
        C->stc = pde_grid__pool(mg, bound);
        if (C->stc == NULL && nexp > 0) {
            return PDE_ENOSPC;
        }
        size_t used = GK(galerkin)(mg, l);
        pde_grid__pool_shrink(mg, bound, used * sizeof(GT));
        pde_memset(F->f, 0, (size_t)F->w * (size_t)F->h * sizeof(GT));
    }
    return 0;
}

/* ---- transfers ---------------------------------------------------------------------------- */

/* (P^T res)(I) in 1/256, for a coarse unknown near a free edge. Fixed point: all of it,
 * each one-sided weight looked up (exact sums, one rounding after). pde_real: only the
 * fine unknowns with standard weights; restrict_level adds the one-sided ones (GL_FREET)
 * afterwards by scattering each once, instead of looking each up for every coarse
 * unknown whose support holds it. */
static GA GK(restrict_careful)(const grid_level *F, const grid_level *C, int cubic,
                               ptrdiff_t oc, int fi, int fj)
{
    const GT *res = (const GT *)F->res;
    int prolong = cubic ? PDE_GRID_CUBIC : PDE_GRID_LINEAR;
    int rp = grid_prolong_radius(prolong);
    GA acc = 0;
    for (int b = -rp; b <= rp; b++) {
        for (int a = -rp; a <= rp; a++) {
            ptrdiff_t o = grid_off(F, fi + a, fj + b);
            if (!GL_UNKNOWN(F->lab[o]) || res[o] == (GT)0) {
                continue;
            }
#if GFX
            acc += (GA)GK(pw_at)(F, C, prolong, fi + a, fj + b, oc, a, b) * (GA)res[o];
#else
            if (!(F->lab[o] & GL_FREET)) {
                acc += (GA)(grid_pw(prolong, a) * grid_pw(prolong, b)) * (GA)res[o];
            }
#endif
        }
    }
#if !GFX
    (void)C;
    (void)oc;
#endif
    return acc;
}

/* f_c = R res_f = P^T res_f at the coarse unknowns; e_c = 0 there. */
static void GK(restrict_level)(const grid_level *F, const grid_level *C, int cubic)
{
    const GT *res = (const GT *)F->res;
    GT *fc = (GT *)C->f;
    GT *ec = (GT *)C->e;
    int nt = cubic ? 5 : 3;
    const int *td = cubic ? GK(tap_cubic_d) : GK(tap_lin_d);
    const int *tw = cubic ? GK(tap_cubic_w) : GK(tap_lin_w);
    bool careful = false;
    for (int ri = 0; ri < C->nruns; ri++) {
        ptrdiff_t off = C->runs[ri].off;
        int len = GRUN_LEN(C->runs[ri]);
        int j = (int)(off / C->w), i0 = (int)(off % C->w);
        int fj = 2 * (C->oy + j) - F->oy;
        for (int k = 0; k < len; k++) {
            int fi = 2 * (C->ox + i0 + k) - F->ox;
            const GT *base = res + grid_off(F, fi, fj);
            GA acc = 0;
            if (C->lab[off + k] & GL_CAREFUL) {
                acc = GK(restrict_careful)(F, C, cubic, off + k, fi, fj);
                fc[off + k] = GSTORE(GDIV(acc, 256));
                ec[off + k] = 0;
                careful = true;
                continue;
            }
            for (int b = 0; b < nt; b++) {
                const GT *row = base + (ptrdiff_t)td[b] * F->w;
                GA sx = 0;
                for (int a = 0; a < nt; a++) {
                    sx += (GA)tw[a] * (GA)row[td[a]];
                }
                acc += (GA)tw[b] * sx;
            }
            fc[off + k] = GSTORE(GDIV(acc, 256));
            ec[off + k] = 0;
        }
    }
#if !GFX
    /* the one-sided weights' share of the careful coarse unknowns */
    for (int ri = 0; careful && ri < F->nruns; ri++) {
        ptrdiff_t off = F->runs[ri].off;
        int len = GRUN_LEN(F->runs[ri]);
        for (int k = 0; k < len; k++) {
            ptrdiff_t o = off + k;
            if (!(F->lab[o] & GL_FREET) || res[o] == (GT)0) {
                continue;
            }
            int32_t co[16];
            int cw[16];
            int nw = pde_grid__pweights(F, C, cubic ? PDE_GRID_CUBIC : PDE_GRID_LINEAR,
                                   F->ox + (int)(o % F->w), F->oy + (int)(o / F->w), co, cw);
            GA r = (GA)res[o] * PDE_R(0.00390625);   /* 1/256 */
            for (int t = 0; t < nw; t++) {
                if (GL_UNKNOWN(C->lab[co[t]])) {
                    fc[co[t]] += (GA)cw[t] * r;
                }
            }
        }
    }
#else
    (void)careful;
#endif
}
/* e_f += P e_c at the fine unknowns. */
static void GK(prolong_level)(const grid_level *F, const grid_level *C, int cubic)
{
    GT *ef = (GT *)F->e;
    const GT *ec = (const GT *)C->e;
    for (int ri = 0; ri < F->nruns; ri++) {
        ptrdiff_t off = F->runs[ri].off;
        int len = GRUN_LEN(F->runs[ri]);
        int j = (int)(off / F->w), i0 = (int)(off % F->w);
        int Y = F->oy + j;
        /* the coarse rows and their weights */
        ptrdiff_t yo[4];
        int yw[4], ny;
        if ((Y & 1) == 0) {
            ny = 1;
            yo[0] = (ptrdiff_t)(Y / 2 - C->oy) * C->w;
            yw[0] = 16;
        } else if (cubic) {
            int J = (Y - 1) / 2 - C->oy;
            ny = 4;
            for (int t = 0; t < 4; t++) {
                yo[t] = (ptrdiff_t)(J - 1 + t) * C->w;
            }
            yw[0] = -1; yw[1] = 9; yw[2] = 9; yw[3] = -1;
        } else {
            int J = (Y - 1) / 2 - C->oy;
            ny = 2;
            yo[0] = (ptrdiff_t)J * C->w;
            yo[1] = (ptrdiff_t)(J + 1) * C->w;
            yw[0] = 8; yw[1] = 8;
        }
        for (int k = 0; k < len; k++) {
            int X = F->ox + i0 + k;
            GA acc = 0;
            if (F->lab[off + k] & GL_FREET) {
                int32_t co[16];
                int cw[16];
                int nw = pde_grid__pweights(F, C, cubic ? PDE_GRID_CUBIC : PDE_GRID_LINEAR, X, Y, co, cw);
                for (int t = 0; t < nw; t++) {
                    acc += (GA)cw[t] * (GA)ec[co[t]];
                }
            } else if ((X & 1) == 0) {
                int I = X / 2 - C->ox;
                for (int t = 0; t < ny; t++) {
                    acc += (GA)(16 * yw[t]) * (GA)ec[yo[t] + I];
                }
            } else if (cubic) {
                int I = (X - 1) / 2 - C->ox;
                for (int t = 0; t < ny; t++) {
                    const GT *row = ec + yo[t] + I;
                    GA sx = (GA)9 * ((GA)row[0] + (GA)row[1]) - ((GA)row[-1] + (GA)row[2]);
                    acc += (GA)yw[t] * sx;
                }
            } else {
                int I = (X - 1) / 2 - C->ox;
                for (int t = 0; t < ny; t++) {
                    const GT *row = ec + yo[t] + I;
                    acc += (GA)yw[t] * (GA)8 * ((GA)row[0] + (GA)row[1]);
                }
            }
            ef[off + k] = GSTORE((GA)ef[off + k] + GDIV(acc, 256));
        }
    }
}

/* ---- grids: scanning, level 0's labels ------------------------------------------------------ */

/* Validates the labels and finds the effective unknowns (UNKNOWN, and KNOWN samples that
 * are invalid when promote). data may be NULL (no promotion). Returns 0 or PDE_EINVAL
 * (bad label; s->bad_x, bad_y). When refuse_invalid, an invalid KNOWN sample returns
 * PDE_EDOM with its position in bad_x, bad_y. */
static int GK(scan)(const GT *data, int stride, int step, const uint8_t *lab, int lstride,
                    int width, int height, bool refuse_invalid, grid_scan *s)
{
    pde_grid__scan_init(s, width, height);
    for (int y = 0; y < height; y++) {
        const uint8_t *lr = lab + (ptrdiff_t)y * lstride;
        const GT *dr = data != NULL ? data + (ptrdiff_t)y * stride : NULL;
        for (int x = 0; x < width; x++) {
            unsigned l = lr[x];
            if (l > 2u) {
                s->bad_x = x;
                s->bad_y = y;
                return PDE_EINVAL;
            }
            if (l == PDE_GRID_UNKNOWN) {
                grid_scan_add(s, x, y);
            } else if (l == PDE_GRID_KNOWN && dr != NULL && GINVALID(dr[(ptrdiff_t)x * step])) {
                if (refuse_invalid) {
                    s->bad_x = x;
                    s->bad_y = y;
                    return PDE_EDOM;
                }
                s->n_promoted++;
                grid_scan_add(s, x, y);
            }
        }
    }
    return 0;
}

/* Level 0's window labels from the grid (promoting invalid known samples when data). */
static void GK(fill_lab0)(grid_level *L, const GT *data, int stride, int step,
                          const uint8_t *lab, int lstride, int width, int height)
{
    for (int j = 0; j < L->h; j++) {
        int y = L->oy + j;
        uint8_t *out = L->lab + (ptrdiff_t)j * L->w;
        for (int i = 0; i < L->w; i++) {
            int x = L->ox + i;
            uint8_t v = PDE_GRID_OUTSIDE;
            if (x >= 0 && x < width && y >= 0 && y < height) {
                v = lab[(ptrdiff_t)y * lstride + x];
                if (v == PDE_GRID_KNOWN && data != NULL &&
                    GINVALID(data[(ptrdiff_t)y * stride + (ptrdiff_t)x * step])) {
                    v = PDE_GRID_UNKNOWN;
                }
            }
            out[i] = v;
        }
    }
}

/* The common start of pde_grid_mg_init and pde_grid_mg_init_fx, in each file for its own
 * type: scan, plan, layout, level-0 labels, pde_grid__build0. PDE_EEMPTY when there is no
 * unknown. */
static int GK(mg_begin)(const uint8_t *label, int width, int height, int label_stride, int op,
                        int type, int transfer, void *work, size_t work_bytes, pde_grid_mg **mg)
{
    if (mg == NULL || !grid_mg_args_ok(label, width, height, label_stride, op, type, transfer)) {
        return PDE_EINVAL;
    }
    *mg = NULL;
    grid_scan s;
    grid_plan pl;
    int err = GK(scan)(NULL, 0, 1, label, label_stride, width, height, false, &s);
    if (err) {
        return err;
    }
    if (s.n_unknown == 0) {
        return PDE_EEMPTY;
    }
    err = pde_grid__plan_make(&s, op, type, grid_transfer(op, transfer), 0, &pl);
    if (err) {
        return err;
    }
    if (work == NULL || work_bytes < pl.fixed) {
        return PDE_ENOSPC;
    }
    pde_grid_mg *m = (pde_grid_mg *)work;
    pde_grid__layout(m, &pl, &s, op, type, grid_transfer(op, transfer), 0, work, work_bytes);
    GK(fill_lab0)(&m->lev[0], NULL, 0, 1, label, label_stride, width, height);
    int wx, wy;
    err = pde_grid__build0(m, &wx, &wy);
    if (err) {
        return err;
    }
    *mg = m;
    return 0;
}

/* ---- smoothing over a ring of 5 rows ------------------------------------------------------- */

/* ring slot of row y (y >= -2) */
static inline int GK(slot)(int y)
{
    return (y + 5) % 5;
}

/* Copies row y of the grid (or OUTSIDE when off the grid) into its ring slot. Rows are
 * width + 4 wide; sample x sits at 2 + x. */
static void GK(ring_load)(GT *rv, uint8_t *rl, int rw, int y, const GT *data, int stride,
                          int step, const uint8_t *lab, int lstride, int width, int height)
{
    GT *v = rv + (ptrdiff_t)GK(slot)(y) * rw;
    uint8_t *l = rl + (ptrdiff_t)GK(slot)(y) * rw;
    for (int i = 0; i < rw; i++) {
        v[i] = 0;
        l[i] = PDE_GRID_OUTSIDE;
    }
    if (y < 0 || y >= height) {
        return;
    }
    const GT *d = data + (ptrdiff_t)y * stride;
    const uint8_t *lr = lab + (ptrdiff_t)y * lstride;
    for (int x = 0; x < width; x++) {
        l[2 + x] = lr[x];
        if (lr[x] != PDE_GRID_OUTSIDE) {
            v[2 + x] = d[(ptrdiff_t)x * step];
        }
    }
}

/* Validates labels and finds the rows holding unknowns; checks that no sample the update
 * reads is invalid. Returns 0 (*y0 > *y1: nothing to do), PDE_EINVAL, PDE_EDOM. */
static int GK(smooth_check)(const GT *data, int stride, int step, const uint8_t *lab,
                            int lstride, int width, int height, int *y0, int *y1)
{
    *y0 = height;
    *y1 = -1;
    for (int y = 0; y < height; y++) {
        for (int x = 0; x < width; x++) {
            uint8_t l = lab[(ptrdiff_t)y * lstride + x];
            if (l > 2u) {
                return PDE_EINVAL;
            }
            if (l != PDE_GRID_UNKNOWN) {
                continue;
            }
            if (y < *y0) { *y0 = y; }
            *y1 = y;
            for (int dy = -2; dy <= 2; dy++) {
                int ady = dy < 0 ? -dy : dy;
                for (int dx = ady - 2; dx <= 2 - ady; dx++) {
                    int xx = x + dx, yy = y + dy;
                    if (xx < 0 || xx >= width || yy < 0 || yy >= height) {
                        continue;
                    }
                    if (lab[(ptrdiff_t)yy * lstride + xx] == PDE_GRID_OUTSIDE) {
                        continue;
                    }
                    if (GINVALID(data[(ptrdiff_t)yy * stride + (ptrdiff_t)xx * step])) {
                        return PDE_EDOM;
                    }
                }
            }
        }
    }
    return 0;
}

static void GK(smooth_grid)(GT *data, int stride, int step, const uint8_t *lab, int lstride,
                            int width, int height, int op, GW w, int steps, int y0, int y1,
                            GT *rv, uint8_t *rl)
{
    int rw = width + 4;
    for (int st = 0; st < steps; st++) {
        for (int y = y0 - 2; y <= y0 + 1; y++) {
            GK(ring_load)(rv, rl, rw, y, data, stride, step, lab, lstride, width, height);
        }
        for (int y = y0; y <= y1; y++) {
            GK(ring_load)(rv, rl, rw, y + 2, data, stride, step, lab, lstride, width, height);
            ptrdiff_t c = (ptrdiff_t)GK(slot)(y) * rw;
            grid_rows r = {
                (ptrdiff_t)GK(slot)(y - 2) * rw - c, (ptrdiff_t)GK(slot)(y - 1) * rw - c,
                (ptrdiff_t)GK(slot)(y + 1) * rw - c, (ptrdiff_t)GK(slot)(y + 2) * rw - c
            };
            const uint8_t *lr = lab + (ptrdiff_t)y * lstride;
            GT *dr = data + (ptrdiff_t)y * stride;
            for (int x = 0; x < width; x++) {
                if (lr[x] != PDE_GRID_UNKNOWN) {
                    continue;
                }
                const GT *v = rv + c + 2 + x;
                const uint8_t *l = rl + c + 2 + x;
                GT u = v[0];
                if (GK(is_full)(op, l, r)) {
                    if (op == PDE_GRID_BIHARMONIC) {
                        u = GRELAX(u, GK(bih_full)(v, r), w, 1, 20);
                    } else {
                        u = GRELAX(u, GK(harm_full)(v, r), w, 1, 4);
                    }
                } else if (op == PDE_GRID_BIHARMONIC) {
                    int diag, g;
                    GA a = GK(bih_gen)(v, l, r, &diag, &g);
                    if (g > 0) {
                        u = GRELAX(u, a, w, 16, 5 * g);
                    }
                } else {
                    int deg;
                    GA a = GK(harm_gen)(v, l, r, &deg);
                    if (deg > 0) {
                        u = GRELAX(u, a, w, 1, deg);
                    }
                }
                dr[(ptrdiff_t)x * step] = u;
            }
        }
    }
}
