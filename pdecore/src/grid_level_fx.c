/*
 * The integer part of pdecore/grid shared by the pde_real and Q16.16 paths: the shape of
 * a multigrid hierarchy, its layout in the caller's workspace, coarse labels, runs of
 * unknowns and the search for sets of unknowns without a known neighbour. Integer only;
 * named _fx so that the Cortex-M0+ symbol check covers it.
 */
#include "grid_impl.h"

void pde_grid__scan_init(grid_scan *s, int width, int height)
{
    pde_memset(s, 0, sizeof(*s));
    s->width = width;
    s->height = height;
    s->bad_x = s->bad_y = -1;
}

/* [floor(a / 2), ceil(b / 2)] for a, b >= 0 */
static void halve(int *a, int *b)
{
    *a = *a / 2;
    *b = (*b + 1) / 2;
}

int pde_grid__plan_make(const grid_scan *s, int op, int type, int prolong, int solver,
                   grid_plan *pl)
{
    pde_memset(pl, 0, sizeof(*pl));
    int nlev = 1;
    while (nlev < PDE_GRID_MAXLEV && s->count[nlev - 1] > GRID_COARSE_N && s->count[nlev] > 0) {
        nlev++;
    }
    pl->nlev = nlev;
    int rp = grid_prolong_radius(prolong);
    int x0 = s->bx0, x1 = s->bx1, y0 = s->by0, y1 = s->by1;
    size_t esize = type == PDE_GRID_FX ? sizeof(int32_t) : sizeof(pde_real);
    size_t fixed = pde_align_up(sizeof(pde_grid_mg));
    size_t pool = 0;
    int c = nlev - 1;
    int64_t bw = 0, nc = s->count[c];
    for (int l = 0; l < nlev; l++) {
        if (l > 0) {
            halve(&x0, &x1);
            halve(&y0, &y1);
        }
        int r = l == 0 ? (op == PDE_GRID_BIHARMONIC ? 2 : 1) : (2 * rp + pl->rad[l - 1]) / 2;
        pl->rad[l] = r < GRID_RMAX ? r : GRID_RMAX;
        int64_t w = (int64_t)(x1 - x0) + 1 + 2 * GRID_PAD;
        int64_t h = (int64_t)(y1 - y0) + 1 + 2 * GRID_PAD;
        if (w * h > ((int64_t)1 << 30)) {
            return PDE_ERANGE;
        }
        pl->ox[l] = x0 - GRID_PAD;
        pl->oy[l] = y0 - GRID_PAD;
        pl->w[l] = (int)w;
        pl->h[l] = (int)h;
        size_t cells = (size_t)(w * h);
        fixed += pde_align_up(cells);                                  /* labels */
        fixed += pde_align_up((size_t)s->count[l] * sizeof(grid_run)); /* runs */
        fixed += 3u * pde_align_up(cells * esize);                     /* e, f, res */
        if (l > 0) {
            fixed += pde_align_up(cells * sizeof(int32_t));            /* idx */
            /* stored rows, worst case: every unknown, every entry (grid_kern.inc) */
            int m = grid_ns(pl->rad[l]) - 1;
            size_t row = 5u + (size_t)m + ((size_t)m + esize - 1u) / esize;
            pool += pde_align_up((size_t)s->count[l] * row * esize);
            pool += pde_align_up(9u * esize);                          /* pure */
        }
        if (l == 0 && solver) {
            fixed += 2u * pde_align_up(cells * esize);                 /* x, p */
        }
        if (l == c) {
            bw = (int64_t)pl->rad[l] * (w + 1);
        }
    }
    if (solver && type == PDE_GRID_REAL && nc * (bw + 1) <= GRID_CHOL_MAX) {
        pl->coarse_chol = 1;
        pl->bw_max = (int)bw;
        pool += pde_align_up((size_t)pl->w[c] * (size_t)pl->h[c] * sizeof(int32_t));
        pool += pde_align_up((size_t)(nc * (bw + 1)) * sizeof(pde_real));
    }
    pl->fixed = fixed;
    pl->bytes = fixed + pool;
    return 0;
}

static void *take(uint8_t **p, size_t n)
{
    void *r = *p;
    *p += pde_align_up(n);
    return r;
}

void pde_grid__layout(pde_grid_mg *mg, const grid_plan *pl, const grid_scan *s, int op, int type,
                 int prolong, int solver, void *work, size_t work_bytes)
{
    uint8_t *p = (uint8_t *)work;
    pde_memset(mg, 0, sizeof(*mg));
    p += pde_align_up(sizeof(pde_grid_mg));
    mg->op = op;
    mg->type = type;
    mg->esize = type == PDE_GRID_FX ? (int)sizeof(int32_t) : (int)sizeof(pde_real);
    mg->prolong = prolong;
    mg->ep = op == PDE_GRID_BIHARMONIC;
    mg->nlev = pl->nlev;
    mg->scan = *s;
    size_t es = (size_t)mg->esize;
    for (int l = 0; l < pl->nlev; l++) {
        grid_level *L = &mg->lev[l];
        L->ox = pl->ox[l];
        L->oy = pl->oy[l];
        L->w = pl->w[l];
        L->h = pl->h[l];
        L->rad = pl->rad[l];
        L->units = type == PDE_GRID_FX ? grid_units_fx(op, l) : 0;
        int t = 0;
        for (int dy = -L->rad; dy <= L->rad; dy++) {
            for (int dx = -L->rad; dx <= L->rad; dx++) {
                L->d[t++] = (ptrdiff_t)dy * L->w + dx;
            }
        }
        size_t cells = (size_t)L->w * (size_t)L->h;
        L->lab = (uint8_t *)take(&p, cells);
        L->runs = (grid_run *)take(&p, (size_t)s->count[l] * sizeof(grid_run));
        L->e = take(&p, cells * es);
        L->f = take(&p, cells * es);
        L->res = take(&p, cells * es);
        pde_memset(L->e, 0, cells * es);
        pde_memset(L->f, 0, cells * es);
        pde_memset(L->res, 0, cells * es);
        if (l > 0) {
            L->idx = (int32_t *)take(&p, cells * sizeof(int32_t));
        }
        if (l == 0 && solver) {
            mg->x = take(&p, cells * es);
            mg->p = take(&p, cells * es);
            pde_memset(mg->x, 0, cells * es);
            pde_memset(mg->p, 0, cells * es);
        }
    }
    mg->coarse_chol = pl->coarse_chol;
    mg->bw = pl->bw_max;
    mg->pool = p;
    mg->bytes_used = (size_t)(p - (uint8_t *)work);
    mg->pool_left = work_bytes > mg->bytes_used ? work_bytes - mg->bytes_used : 0;
}

void *pde_grid__pool(pde_grid_mg *mg, size_t n)
{
    size_t a = pde_align_up(n);
    if (a > mg->pool_left) {
        return NULL;
    }
    void *r = mg->pool;
    mg->pool += a;
    mg->pool_left -= a;
    mg->bytes_used += a;
    return r;
}

void pde_grid__pool_shrink(pde_grid_mg *mg, size_t bytes, size_t used)
{
    size_t give = pde_align_up(bytes) - pde_align_up(used);
    mg->pool -= give;
    mg->pool_left += give;
    mg->bytes_used -= give;
}

/* Coarse labels: level sample (I, J) is fine sample (2I, 2J); OUTSIDE beyond the fine
 * window (never read: see GRID_PAD). An OUTSIDE coarse cell gets GL_SHIELD when it lies
 * behind known samples: next to a fine KNOWN sample (a clamping ring that subsampling
 * thins away), or out of reach (rp steps through OUTSIDE cells) of every fine unknown.
 * The error is zero there anyway, so the transfers may read it as 0; only at a free edge
 * (unknown next to OUTSIDE) do they go one-sided. mark: F->w * F->h bytes of scratch. */
static void coarse_labels(const grid_level *F, grid_level *C, int rp, uint8_t *mark)
{
    size_t cells = (size_t)F->w * (size_t)F->h;
    for (size_t k = 0; k < cells; k++) {
        mark[k] = GL_UNKNOWN(F->lab[k]) ? 1u : 0u;
    }
    for (int step = 1; step <= rp; step++) {
        for (int j = 1; j < F->h - 1; j++) {
            for (int i = 1; i < F->w - 1; i++) {
                ptrdiff_t o = grid_off(F, i, j);
                if (mark[o] != 0u || (F->lab[o] & GL_MASK) != PDE_GRID_OUTSIDE) {
                    continue;
                }
                for (int b = -1; b <= 1 && mark[o] == 0u; b++) {
                    for (int a = -1; a <= 1; a++) {
                        uint8_t m = mark[o + (ptrdiff_t)b * F->w + a];
                        if (m != 0u && m <= (uint8_t)step) {
                            mark[o] = (uint8_t)(step + 1);
                            break;
                        }
                    }
                }
            }
        }
    }
    for (int j = 0; j < C->h; j++) {
        int fj = 2 * (C->oy + j) - F->oy;
        uint8_t *out = C->lab + (ptrdiff_t)j * C->w;
        for (int i = 0; i < C->w; i++) {
            int fi = 2 * (C->ox + i) - F->ox;
            uint8_t v = PDE_GRID_OUTSIDE | GL_SHIELD;
            if (fi >= 0 && fi < F->w && fj >= 0 && fj < F->h) {
                ptrdiff_t fo = grid_off(F, fi, fj);
                v = (uint8_t)(F->lab[fo] & GL_MASK);
                bool known_next = false;
                for (int b = -1; b <= 1 && v == PDE_GRID_OUTSIDE && !known_next; b++) {
                    for (int a = -1; a <= 1; a++) {
                        int ii = fi + a, jj = fj + b;
                        if (ii >= 0 && ii < F->w && jj >= 0 && jj < F->h &&
                            (F->lab[grid_off(F, ii, jj)] & GL_MASK) == PDE_GRID_KNOWN) {
                            known_next = true;
                            break;
                        }
                    }
                }
                if (v == PDE_GRID_OUTSIDE && (mark[fo] == 0u || known_next)) {
                    v |= GL_SHIELD;
                }
            }
            out[i] = v;
        }
    }
    pde_memset(mark, 0, cells);
}

/* Counts a level's unknowns; at level 0 also GL_GENERIC (incomplete stencil) and GL_INT
 * (the unknown and its 4 neighbours are unknowns). */
static void mark_flags(int op, grid_level *L, bool level0)
{
    ptrdiff_t s = L->w;
    L->n = 0;
    L->n_generic = 0;
    for (int j = GRID_PAD; j < L->h - GRID_PAD; j++) {
        for (int i = GRID_PAD; i < L->w - GRID_PAD; i++) {
            uint8_t *l = L->lab + grid_off(L, i, j);
            if (!GL_UNKNOWN(*l)) {
                continue;
            }
            L->n++;
            if (!level0) {
                continue;
            }
            if (GL_UNKNOWN(l[-1]) && GL_UNKNOWN(l[1]) && GL_UNKNOWN(l[-s]) && GL_UNKNOWN(l[s])) {
                *l |= GL_INT;
            }
            bool full = GL_ACTIVE(l[-1]) && GL_ACTIVE(l[1]) && GL_ACTIVE(l[-s]) &&
                        GL_ACTIVE(l[s]);
            if (full && op == PDE_GRID_BIHARMONIC) {
                full = GL_ACTIVE(l[-s - 1]) && GL_ACTIVE(l[-s + 1]) && GL_ACTIVE(l[s - 1]) &&
                       GL_ACTIVE(l[s + 1]) && GL_ACTIVE(l[-2]) && GL_ACTIVE(l[2]) &&
                       GL_ACTIVE(l[-2 * s]) && GL_ACTIVE(l[2 * s]);
            }
            if (!full) {
                *l |= GL_GENERIC;
                L->n_generic++;
            }
        }
    }
}

/* Breadth-first search over 4-connected unknowns with the queue in `queue` (room for
 * L->n offsets). Returns PDE_ESINGULAR, *where = its first sample, at a set with no
 * KNOWN 4-neighbour. */
static int components(grid_level *L, int32_t *queue, ptrdiff_t *where)
{
    ptrdiff_t s = L->w;
    const ptrdiff_t nb[4] = { -1, 1, -s, s };
    int qn = 0;
    for (int j = GRID_PAD; j < L->h - GRID_PAD; j++) {
        for (int i = GRID_PAD; i < L->w - GRID_PAD; i++) {
            ptrdiff_t o0 = grid_off(L, i, j);
            if (!GL_UNKNOWN(L->lab[o0]) || (L->lab[o0] & GL_MARK)) {
                continue;
            }
            int q0 = qn;
            bool known = false;
            queue[qn++] = (int32_t)o0;
            L->lab[o0] |= GL_MARK;
            for (int qi = q0; qi < qn; qi++) {
                ptrdiff_t o = queue[qi];
                for (int k = 0; k < 4; k++) {
                    uint8_t *l = &L->lab[o + nb[k]];
                    if ((*l & GL_MASK) == PDE_GRID_KNOWN) {
                        known = true;
                    } else if (GL_UNKNOWN(*l) && !(*l & GL_MARK)) {
                        *l |= GL_MARK;
                        queue[qn++] = (int32_t)(o + nb[k]);
                    }
                }
            }
            if (!known) {
                *where = o0;
                return PDE_ESINGULAR;
            }
        }
    }
    return 0;
}

static void clear_marks(grid_level *L)
{
    size_t cells = (size_t)L->w * (size_t)L->h;
    for (size_t k = 0; k < cells; k++) {
        L->lab[k] &= (uint8_t)~GL_MARK;
    }
}

void pde_grid__make_runs(grid_level *L)
{
    L->nruns = 0;
    for (int j = GRID_PAD; j < L->h - GRID_PAD; j++) {
        int open = 0;
        for (int i = GRID_PAD; i < L->w - GRID_PAD; i++) {
            ptrdiff_t o = grid_off(L, i, j);
            uint8_t l = L->lab[o];
            if (!GL_UNKNOWN(l)) {
                open = 0;
                continue;
            }
            unsigned fl = (unsigned)(l & GL_GENERIC);
            if (open && GRUN_FLAGS(L->runs[L->nruns - 1]) == fl) {
                L->runs[L->nruns - 1].len_flags++;
            } else {
                grid_run nr = { (int32_t)o, (int32_t)(1u | (fl << 24)) };
                L->runs[L->nruns++] = nr;
                open = 1;
            }
        }
    }
}

int pde_grid__index(const grid_level *L, int32_t *idx, unsigned mask)
{
    size_t cells = (size_t)L->w * (size_t)L->h;
    for (size_t k = 0; k < cells; k++) {
        idx[k] = -1;
    }
    int32_t n = 0;
    for (int ri = 0; ri < L->nruns; ri++) {
        for (int k = 0; k < GRUN_LEN(L->runs[ri]); k++) {
            ptrdiff_t o = L->runs[ri].off + k;
            if (mask == 0u || (L->lab[o] & mask)) {
                idx[o] = n++;
            }
        }
    }
    return n;
}

/* GL_FREET on level-l unknowns whose standard prolongation stencil meets an OUTSIDE
 * coarse node, GL_CAREFUL on coarse unknowns whose restriction support holds one. */
static void mark_transfer(grid_level *F, grid_level *C, int prolong)
{
    int rp = grid_prolong_radius(prolong);
    for (int j = GRID_PAD; j < F->h - GRID_PAD; j++) {
        for (int i = GRID_PAD; i < F->w - GRID_PAD; i++) {
            uint8_t *l = F->lab + grid_off(F, i, j);
            if (!GL_UNKNOWN(*l)) {
                continue;
            }
            int X = F->ox + i, Y = F->oy + j;
            int x0 = (X & 1) ? (X - 1) / 2 - (rp == 3 ? 1 : 0) : X / 2;
            int x1 = (X & 1) ? (X - 1) / 2 + (rp == 3 ? 2 : 1) : X / 2;
            int y0 = (Y & 1) ? (Y - 1) / 2 - (rp == 3 ? 1 : 0) : Y / 2;
            int y1 = (Y & 1) ? (Y - 1) / 2 + (rp == 3 ? 2 : 1) : Y / 2;
            bool freet = false;
            for (int J = y0; J <= y1 && !freet; J++) {
                for (int I = x0; I <= x1; I++) {
                    if (!GL_TACTIVE(C->lab[grid_off(C, I - C->ox, J - C->oy)])) {
                        freet = true;
                        break;
                    }
                }
            }
            if (freet) {
                *l |= GL_FREET;
            }
        }
    }
    for (int j = GRID_PAD; j < C->h - GRID_PAD; j++) {
        for (int i = GRID_PAD; i < C->w - GRID_PAD; i++) {
            uint8_t *lc = C->lab + grid_off(C, i, j);
            if (!GL_UNKNOWN(*lc)) {
                continue;
            }
            const uint8_t *lf = F->lab + grid_off(F, 2 * (C->ox + i) - F->ox, 2 * (C->oy + j) - F->oy);
            bool care = false;
            for (int b = -rp; b <= rp && !care; b++) {
                for (int a = -rp; a <= rp; a++) {
                    if (lf[(ptrdiff_t)b * F->w + a] & GL_FREET) {
                        care = true;
                        break;
                    }
                }
            }
            if (care) {
                *lc |= GL_CAREFUL;
            }
        }
    }
}

int pde_grid__build0(pde_grid_mg *mg, int *where_x, int *where_y)
{
    for (int l = 1; l < mg->nlev; l++) {
        coarse_labels(&mg->lev[l - 1], &mg->lev[l], grid_prolong_radius(mg->prolong),
                      (uint8_t *)mg->lev[l - 1].res);
    }
    for (int l = 0; l < mg->nlev; l++) {
        mark_flags(mg->op, &mg->lev[l], l == 0);
    }
    for (int l = 0; l + 1 < mg->nlev; l++) {
        mark_transfer(&mg->lev[l], &mg->lev[l + 1], mg->prolong);
    }
    grid_level *L = &mg->lev[0];
    ptrdiff_t where = -1;
    int err = components(L, (int32_t *)L->res, &where);
    clear_marks(L);
    pde_memset(L->res, 0, (size_t)L->w * (size_t)L->h * (size_t)mg->esize);
    if (err) {
        *where_x = L->ox + (int)(where % L->w);
        *where_y = L->oy + (int)(where / L->w);
        return err;
    }
    pde_grid__make_runs(L);
    mg->nc = mg->lev[mg->nlev - 1].n;
    return 0;
}

/* 1D rule at fine coordinate X (level coords) over coarse nodes whose activity act(k)
 * for k = 0..3 means coarse index I0 - 1 + k (odd X: I0 = (X - 1) / 2) or k = 1 means
 * X / 2 (even X). Writes coarse indices and weights (sixteenths); returns the count. */
static int rule1d(int prolong, int X, const bool act[4], int *idx, int *wt)
{
    if ((X & 1) == 0) {
        if (!act[1]) {
            return 0;
        }
        idx[0] = X / 2;
        wt[0] = 16;
        return 1;
    }
    int I0 = (X - 1) / 2;
    bool a = act[0], b = act[1], c = act[2], d = act[3];
    int n = 0;
    if (prolong == PDE_GRID_CUBIC && a && b && c && d) {
        idx[0] = I0 - 1; wt[0] = -1;
        idx[1] = I0;     wt[1] = 9;
        idx[2] = I0 + 1; wt[2] = 9;
        idx[3] = I0 + 2; wt[3] = -1;
        return 4;
    }
    if (prolong == PDE_GRID_CUBIC && b && c && (a || d)) {
        if (d) {
            idx[0] = I0; wt[0] = 6;
            idx[1] = I0 + 1; wt[1] = 12;
            idx[2] = I0 + 2; wt[2] = -2;
        } else {
            idx[0] = I0 - 1; wt[0] = -2;
            idx[1] = I0; wt[1] = 12;
            idx[2] = I0 + 1; wt[2] = 6;
        }
        return 3;
    }
    if (b && c) {
        idx[0] = I0; wt[0] = 8;
        idx[1] = I0 + 1; wt[1] = 8;
        return 2;
    }
    if (b) {
        idx[n] = I0; wt[n++] = 16;
    } else if (c) {
        idx[n] = I0 + 1; wt[n++] = 16;
    }
    return n;
}

static bool c_active(const grid_level *C, int I, int J)
{
    int i = I - C->ox, j = J - C->oy;
    if (i < 0 || i >= C->w || j < 0 || j >= C->h) {
        return false;
    }
    return GL_TACTIVE(C->lab[grid_off(C, i, j)]);
}

int pde_grid__pweights(const grid_level *F, const grid_level *C, int prolong, int X, int Y,
                  int32_t *off, int *w)
{
    (void)F;
    /* the coarse rows of the y rule */
    int J0 = (Y & 1) ? (Y - 1) / 2 : Y / 2;
    int rows[4], nr = 0;
    if (Y & 1) {
        for (int k = 0; k < 4; k++) {
            rows[nr++] = J0 - 1 + k;
        }
    } else {
        rows[0] = J0 - 1;   /* placeholders: even Y uses row k = 1 only */
        rows[1] = J0;
        rows[2] = J0 + 1;
        rows[3] = J0 + 2;
        nr = 4;
    }
    int xi[4][4], xw[4][4], xn[4];
    bool rowact[4];
    int I0 = (X & 1) ? (X - 1) / 2 : X / 2;
    for (int r = 0; r < nr; r++) {
        bool act[4];
        for (int k = 0; k < 4; k++) {
            act[k] = (X & 1) ? c_active(C, I0 - 1 + k, rows[r]) : (k == 1 && c_active(C, I0, rows[r]));
        }
        xn[r] = rule1d(prolong, X, act, xi[r], xw[r]);
        rowact[r] = xn[r] > 0;
    }
    if (!(Y & 1)) {
        rowact[0] = rowact[2] = rowact[3] = false;
    }
    int yi[4], yw[4];
    int ny = rule1d(prolong, Y, rowact, yi, yw);
    int n = 0;
    for (int t = 0; t < ny; t++) {
        int r = yi[t] - (J0 - 1);
        if (!(Y & 1)) {
            r = 1;
        }
        for (int k = 0; k < xn[r]; k++) {
            off[n] = (int32_t)grid_off(C, xi[r][k] - C->ox, yi[t] - C->oy);
            w[n++] = yw[t] * xw[r][k];
        }
    }
    return n;
}
