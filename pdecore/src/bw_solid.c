/*
 * The solid mapping of a wound (pdecore/bw.h, wound paper section 4.2): the 3D
 * biharmonic equation on the parameter solid u x v x w with Navier conditions, as two
 * Poisson solves by geometric multigrid, and the mass as the exact integral of det J
 * of the blockwise triquadratic interpolant.
 */
#include "pdecore/bw.h"
#include "pdecore/pdmath.h"

#define MAX_LEVELS 16
#define MAX_CYCLES 60
#define PRE_SMOOTH 2
#define POST_SMOOTH 2
#define COARSE_SWEEPS 40

typedef struct grid {
    int nu, nv, nw;    /* cells in u and w, nodes (periodic) in v */
    pde_real cu, cv, cw; /* 1/h^2 per direction */
    pde_real *x, *f, *r;
} grid;

static size_t nodes(int nu, int nv, int nw)
{
    return (size_t)(nu + 1) * (size_t)nv * (size_t)(nw + 1);
}

static bool sizes_ok(int nu, int nv, int nw)
{
    if (nu < 2 || nw < 2 || nv < 4 || (nu & 1) || (nw & 1) || (nv & 1)) {
        return false;
    }
    if (nu > 4096 || nw > 4096 || nv > 4096) {
        return false;
    }
    return nodes(nu, nv, nw) <= (size_t)PDE_BW_SOLID_MAX_NODES;
}

static int level_count(int nu, int nv, int nw)
{
    int L = 1;
    while (L < MAX_LEVELS && (nu & 1) == 0 && (nw & 1) == 0 && (nv & 1) == 0 &&
           nu / 2 >= 2 && nw / 2 >= 2 && nv / 2 >= 4) {
        nu /= 2;
        nw /= 2;
        nv /= 2;
        L++;
    }
    return L;
}

size_t pde_bw_solid_workspace_size(int nu, int nv, int nw)
{
    if (!sizes_ok(nu, nv, nw)) {
        return 0;
    }
    const int L = level_count(nu, nv, nw);
    /* level 0: scratch field, f, r; coarser levels: x, f, r */
    size_t total = 0;
    for (int l = 0; l < L; l++) {
        total += 3u * pde_align_up(nodes(nu >> l, nv >> l, nw >> l) * sizeof(pde_real));
    }
    return total;
}

#define IDX(g, i, j, k) ((((size_t)(k) * (size_t)(g)->nv) + (size_t)(j)) * (size_t)((g)->nu + 1) + (size_t)(i))

static void grid_setup(grid *g, int nu, int nv, int nw)
{
    g->nu = nu;
    g->nv = nv;
    g->nw = nw;
    const pde_real hu = PDE_R(1) / (pde_real)nu, hw = PDE_R(1) / (pde_real)nw;
    const pde_real hv = PDE_TWO_PI / (pde_real)nv;
    g->cu = PDE_R(1) / (hu * hu);
    g->cv = PDE_R(1) / (hv * hv);
    g->cw = PDE_R(1) / (hw * hw);
}

static bool is_face(const grid *g, int i, int k)
{
    return i == 0 || i == g->nu || k == 0 || k == g->nw;
}

/* Offsets of the v-line (j, k) and of its periodic neighbours j-1 and j+1. */
typedef struct line {
    size_t base, bm, bp;
} line;

static inline line line_at(const grid *g, int j, int k)
{
    const size_t sv = (size_t)(g->nu + 1), row = (size_t)k * (size_t)g->nv;
    const size_t jm = (size_t)(j == 0 ? g->nv - 1 : j - 1);
    const size_t jp = (size_t)(j == g->nv - 1 ? 0 : j + 1);
    line l = {(row + (size_t)j) * sv, (row + jm) * sv, (row + jp) * sv};
    return l;
}

/* cu (x_W + x_E) + cv (x_S + x_N) + cw (x_D + x_U) at interior node i of a line. */
static inline pde_real neighbours(const grid *g, const pde_real *x, const line *l, int i)
{
    const size_t p = l->base + (size_t)i, sw = (size_t)(g->nu + 1) * (size_t)g->nv;
    return g->cu * (x[p - 1] + x[p + 1]) + g->cv * (x[l->bm + (size_t)i] + x[l->bp + (size_t)i]) +
           g->cw * (x[p - sw] + x[p + sw]);
}

/* Red-black Gauss-Seidel sweeps on Delta x = f (interior nodes). nv is even, so the
 * colouring (i + j + k) mod 2 is consistent across the periodic seam. */
static void smooth(grid *g, int sweeps)
{
    const pde_real inv_d = PDE_R(1) / (PDE_R(2) * (g->cu + g->cv + g->cw));
    pde_real *x = g->x;
    const pde_real *f = g->f;
    for (int s = 0; s < sweeps; s++) {
        for (int colour = 0; colour < 2; colour++) {
            for (int k = 1; k < g->nw; k++) {
                for (int j = 0; j < g->nv; j++) {
                    const line l = line_at(g, j, k);
                    for (int i = 1 + ((1 + j + k + colour) & 1); i < g->nu; i += 2) {
                        const size_t p = l.base + (size_t)i;
                        x[p] = (neighbours(g, x, &l, i) - f[p]) * inv_d;
                    }
                }
            }
        }
    }
}

/* r = f - Delta x on interior nodes, 0 on faces; returns max |r|. */
static pde_real residual(grid *g)
{
    const pde_real d = PDE_R(2) * (g->cu + g->cv + g->cw);
    const pde_real *x = g->x;
    pde_real rmax = PDE_R(0);
    for (int k = 0; k <= g->nw; k++) {
        for (int j = 0; j < g->nv; j++) {
            const line l = line_at(g, j, k);
            for (int i = 0; i <= g->nu; i++) {
                const size_t p = l.base + (size_t)i;
                if (is_face(g, i, k)) {
                    g->r[p] = PDE_R(0);
                    continue;
                }
                const pde_real r = g->f[p] - (neighbours(g, x, &l, i) - d * x[p]);
                g->r[p] = r;
                rmax = pde_fmax(rmax, pde_fabs(r));
            }
        }
    }
    return rmax;
}

/* Full weighting of the fine residual into the coarse right-hand side. */
static void restrict_fw(const grid *fine, grid *coarse)
{
    static const pde_real w[3] = {PDE_R(0.25), PDE_R(0.5), PDE_R(0.25)};
    for (int K = 0; K <= coarse->nw; K++) {
        for (int J = 0; J < coarse->nv; J++) {
            for (int I = 0; I <= coarse->nu; I++) {
                const size_t P = IDX(coarse, I, J, K);
                coarse->x[P] = PDE_R(0);
                if (is_face(coarse, I, K)) {
                    coarse->f[P] = PDE_R(0);
                    continue;
                }
                pde_real s = PDE_R(0);
                for (int dk = -1; dk <= 1; dk++) {
                    for (int dj = -1; dj <= 1; dj++) {
                        int j = 2 * J + dj;
                        j = j < 0 ? j + fine->nv : (j >= fine->nv ? j - fine->nv : j);
                        for (int di = -1; di <= 1; di++) {
                            s += w[dk + 1] * w[dj + 1] * w[di + 1] *
                                 fine->r[IDX(fine, 2 * I + di, j, 2 * K + dk)];
                        }
                    }
                }
                coarse->f[P] = s;
            }
        }
    }
}

/* x_fine += trilinear interpolation of x_coarse (interior fine nodes). */
static void prolong_add(const grid *coarse, grid *fine)
{
    for (int k = 1; k < fine->nw; k++) {
        const int k0 = k / 2, k1 = (k + 1) / 2;
        for (int j = 0; j < fine->nv; j++) {
            const int j0 = j / 2, j1 = ((j + 1) / 2) % coarse->nv;
            for (int i = 1; i < fine->nu; i++) {
                const int i0 = i / 2, i1 = (i + 1) / 2;
                pde_real s = PDE_R(0);
                const int ks[2] = {k0, k1}, js[2] = {j0, j1}, is[2] = {i0, i1};
                for (int a = 0; a < 2; a++) {
                    for (int b = 0; b < 2; b++) {
                        for (int c = 0; c < 2; c++) {
                            s += coarse->x[IDX(coarse, is[c], js[b], ks[a])];
                        }
                    }
                }
                fine->x[IDX(fine, i, j, k)] += PDE_R(0.125) * s;
            }
        }
    }
}

/* One V-cycle from level l down to the coarsest, L - 1; one call per level:
 * recursion depth <= 16 (MAX_LEVELS; scripts/stack.py counts it). */
static void vcycle(grid *lv, int l, int L)
{
    grid *g = &lv[l];
    if (l == L - 1) {
        smooth(g, COARSE_SWEEPS);
        return;
    }
    smooth(g, PRE_SMOOTH);
    (void)residual(g);
    restrict_fw(g, &lv[l + 1]);
    vcycle(lv, l + 1, L);
    prolong_add(&lv[l + 1], g);
    smooth(g, POST_SMOOTH);
}

/* The Coons (transfinite) blend of the four faces, in every (u, w) section. */
static void coons_fill(grid *g)
{
    for (int j = 0; j < g->nv; j++) {
        const pde_real c00 = g->x[IDX(g, 0, j, 0)], c10 = g->x[IDX(g, g->nu, j, 0)];
        const pde_real c01 = g->x[IDX(g, 0, j, g->nw)], c11 = g->x[IDX(g, g->nu, j, g->nw)];
        for (int k = 1; k < g->nw; k++) {
            const pde_real w = (pde_real)k / (pde_real)g->nw;
            const pde_real x0 = g->x[IDX(g, 0, j, k)], x1 = g->x[IDX(g, g->nu, j, k)];
            for (int i = 1; i < g->nu; i++) {
                const pde_real u = (pde_real)i / (pde_real)g->nu;
                const pde_real y0 = g->x[IDX(g, i, j, 0)], y1 = g->x[IDX(g, i, j, g->nw)];
                g->x[IDX(g, i, j, k)] =
                    (PDE_R(1) - u) * x0 + u * x1 + (PDE_R(1) - w) * y0 + w * y1 -
                    ((PDE_R(1) - u) * (PDE_R(1) - w) * c00 + u * (PDE_R(1) - w) * c10 +
                     (PDE_R(1) - u) * w * c01 + u * w * c11);
            }
        }
    }
}

/* Solves Delta x = f on level 0 by V-cycles from the Coons blend of x's faces. */
static int poisson(grid *lv, int L, pde_real tol, pde_bw_solid_info *info)
{
    grid *g = &lv[0];
    coons_fill(g);
    pde_real fmax = PDE_R(0), xmax = PDE_R(0);
    const size_t n = nodes(g->nu, g->nv, g->nw);
    for (size_t p = 0; p < n; p++) {
        fmax = pde_fmax(fmax, pde_fabs(g->f[p]));
        xmax = pde_fmax(xmax, pde_fabs(g->x[p]));
    }
    const pde_real scale = fmax + PDE_R(2) * (g->cu + g->cv + g->cw) * xmax;
    pde_real r0 = residual(g), r = r0, prev = r0;
    /* the rate is measured over the cycles above round-off */
    const pde_real floor_r = PDE_R(16) * PDE_REAL_EPS * scale;
    pde_real r_above = r0, r_first = r0;
    int cycles = 0, cycles_above = 0;
    bool done = !(scale > PDE_R(0)) || r <= tol * scale;
    while (!done && cycles < MAX_CYCLES) {
        vcycle(lv, 0, L);
        cycles++;
        r = residual(g);
        if (!pde_isfinite(r)) {
            return PDE_ECONV;
        }
        if (cycles == 1) {
            r_first = r;
        }
        if (r > floor_r) {
            r_above = r;
            cycles_above = cycles;
        }
        /* converged, or stalled at round-off (multigrid gains well over 2x a cycle
         * until then) */
        done = r <= tol * scale ||
               (r > PDE_R(0.5) * prev && r <= PDE_R(256) * PDE_REAL_EPS * scale);
        prev = r;
    }
    if (info != NULL) {
        info->cycles += cycles;
        /* a start already near round-off says nothing about the rate */
        if (cycles > 0 && r0 > PDE_R(100) * floor_r) {
            pde_real rate = cycles_above > 0
                                ? pde_exp(pde_log(r_above / r0) / (pde_real)cycles_above)
                                : r_first / r0;
            info->rate = pde_fmax(info->rate, rate);
        }
        info->change = scale > PDE_R(0) ? r / scale : PDE_R(0);
    }
    return done ? 0 : PDE_ECONV;
}

/* Carves the levels out of the workspace; level 0 uses x0 as its field. */
static int levels_setup(grid *lv, int nu, int nv, int nw, pde_real *x0, void *work,
                        pde_real **scratch)
{
    const int L = level_count(nu, nv, nw);
    unsigned char *w = (unsigned char *)work;
    for (int l = 0; l < L; l++) {
        grid *g = &lv[l];
        grid_setup(g, nu >> l, nv >> l, nw >> l);
        const size_t bytes = pde_align_up(nodes(g->nu, g->nv, g->nw) * sizeof(pde_real));
        pde_real *a = (pde_real *)w;
        w += bytes;
        g->f = (pde_real *)w;
        w += bytes;
        g->r = (pde_real *)w;
        w += bytes;
        if (l == 0) {
            *scratch = a;
            g->x = x0;
        } else {
            g->x = a;
        }
    }
    return L;
}

static pde_real default_tol(void)
{
    return PDE_REAL_IS_FLOAT ? PDE_R(1e-7) : PDE_R(1e-13);
}

/* The biharmonic solve of one field: x on level 0 (faces set), lap face values or NULL,
 * y a scratch field for the Laplacian when lap is given. */
static int solve_field(grid *lv, int L, pde_real *y, const pde_real *lap, pde_real tol,
                       pde_bw_solid_info *info)
{
    grid *g = &lv[0];
    const size_t n = nodes(g->nu, g->nv, g->nw);
    bool lap_zero = true;
    if (lap != NULL) {
        for (size_t p = 0; p < n && lap_zero; p++) {
            const size_t ip = p % (size_t)(g->nu + 1);
            const size_t kp = p / ((size_t)(g->nu + 1) * (size_t)g->nv);
            if (is_face(g, (int)ip, (int)kp) && lap[p] != PDE_R(0)) {
                lap_zero = false;
            }
        }
    }
    if (!lap_zero) {
        /* Delta Y = 0, Y = lap on the faces */
        pde_real *xsave = g->x;
        for (size_t p = 0; p < n; p++) {
            y[p] = lap[p];
            g->f[p] = PDE_R(0);
        }
        g->x = y;
        int err = poisson(lv, L, tol, info);
        g->x = xsave;
        if (err) {
            return err;
        }
        for (size_t p = 0; p < n; p++) {
            g->f[p] = y[p];
        }
    } else {
        for (size_t p = 0; p < n; p++) {
            g->f[p] = PDE_R(0);
        }
    }
    return poisson(lv, L, tol, info);
}

/* PDE_EDOM when a face value (ncomp reals per node) is not finite. */
static int check_faces(int nu, int nv, int nw, const pde_real *x, size_t ncomp)
{
    grid g;
    grid_setup(&g, nu, nv, nw);
    for (int k = 0; k <= nw; k++) {
        for (int j = 0; j < nv; j++) {
            for (int i = 0; i <= nu; i++) {
                if (!is_face(&g, i, k)) {
                    continue;
                }
                for (size_t c = 0; c < ncomp; c++) {
                    if (!pde_isfinite(x[IDX(&g, i, j, k) * ncomp + c])) {
                        return PDE_EDOM;
                    }
                }
            }
        }
    }
    return 0;
}

int pde_bw_solid_solve(int nu, int nv, int nw, pde_real *x, const pde_real *lap,
                       pde_real tol, void *work, size_t work_bytes,
                       pde_bw_solid_info *info)
{
    if (x == NULL || !sizes_ok(nu, nv, nw) || !(tol >= PDE_R(0))) {
        return PDE_EINVAL;
    }
    if (work == NULL || work_bytes < pde_bw_solid_workspace_size(nu, nv, nw)) {
        return PDE_ENOSPC;
    }
    int err = check_faces(nu, nv, nw, x, 1);
    if (!err && lap != NULL) {
        err = check_faces(nu, nv, nw, lap, 1);
    }
    if (err) {
        return err;
    }
    if (tol == PDE_R(0)) {
        tol = default_tol();
    }
    grid lv[MAX_LEVELS];
    pde_real *scratch;
    const int L = levels_setup(lv, nu, nv, nw, x, work, &scratch);
    pde_bw_solid_info local = {0, L, PDE_R(0), PDE_R(0)};
    err = solve_field(lv, L, scratch, lap, tol, &local);
    if (info != NULL) {
        *info = local;
    }
    return err;
}

/* Evaluates a chain at global u (patch p covers [p/count, (p+1)/count]). */
/* Row i (u = i/nu) of a face: the chain's patch at that u evaluated on the nv angles,
 * written with stride (reals) from xyz. */
static int chain_ring(const pde_bw_chain *ch, pde_real u, int nv, pde_real *xyz, int stride)
{
    const pde_real su = u * (pde_real)ch->count;
    int p = (int)pde_floor(su);
    p = pde_imax(0, pde_imin(p, ch->count - 1));
    pde_real ul = su - (pde_real)p;
    ul = pde_fmin(PDE_R(1), pde_fmax(PDE_R(0), ul));
    return pde_bw_eval_ring(ch->patches[p], ul, nv, xyz, stride);
}

static bool chain_ok(const pde_bw_chain *ch)
{
    if (ch == NULL || ch->patches == NULL || ch->count < 1 || ch->count > 8) {
        return false;
    }
    for (int p = 0; p < ch->count; p++) {
        if (ch->patches[p] == NULL) {
            return false;
        }
    }
    return true;
}

int pde_bw_solid_map(const pde_bw_chain *lid, const pde_bw_chain *bed, int nu, int nv,
                     int nw, pde_real *xyz, void *work, size_t work_bytes,
                     pde_bw_solid_info *info)
{
    if (!chain_ok(lid) || !chain_ok(bed) || xyz == NULL || !sizes_ok(nu, nv, nw)) {
        return PDE_EINVAL;
    }
    if (work == NULL || work_bytes < pde_bw_solid_workspace_size(nu, nv, nw)) {
        return PDE_ENOSPC;
    }
    grid g;
    grid_setup(&g, nu, nv, nw);
    /* faces w = 0 (lid) and w = 1 (bed), a ring of nv nodes at each u */
    const int vstride = 3 * (nu + 1);
    for (int i = 0; i <= nu; i++) {
        const pde_real u = (pde_real)i / (pde_real)nu;
        int err = chain_ring(lid, u, nv, &xyz[3 * IDX(&g, i, 0, 0)], vstride);
        if (!err) {
            err = chain_ring(bed, u, nv, &xyz[3 * IDX(&g, i, 0, nw)], vstride);
        }
        if (err) {
            return err;
        }
    }
    for (int j = 0; j < nv; j++) {
        /* faces u = 0 and u = 1: lid to bed, linear in w */
        for (int k = 1; k < nw; k++) {
            const pde_real w = (pde_real)k / (pde_real)nw;
            for (int e = 0; e < 2; e++) {
                const int i = e == 0 ? 0 : nu;
                for (int c = 0; c < 3; c++) {
                    xyz[3 * IDX(&g, i, j, k) + (size_t)c] =
                        (PDE_R(1) - w) * xyz[3 * IDX(&g, i, j, 0) + (size_t)c] +
                        w * xyz[3 * IDX(&g, i, j, nw) + (size_t)c];
                }
            }
        }
    }
    int err = check_faces(nu, nv, nw, xyz, 3);
    if (err) {
        return err;
    }
    grid lv[MAX_LEVELS];
    pde_real *field;
    const int L = levels_setup(lv, nu, nv, nw, NULL, work, &field);
    lv[0].x = field;
    pde_bw_solid_info local = {0, L, PDE_R(0), PDE_R(0)};
    const size_t n = nodes(nu, nv, nw);
    for (int c = 0; c < 3; c++) {
        for (size_t p = 0; p < n; p++) {
            field[p] = xyz[3 * p + (size_t)c];
        }
        err = solve_field(lv, L, NULL, NULL, default_tol(), &local);
        if (err) {
            break;
        }
        for (size_t p = 0; p < n; p++) {
            xyz[3 * p + (size_t)c] = field[p];
        }
    }
    if (info != NULL) {
        *info = local;
    }
    return err;
}

int pde_bw_solid_mass(const pde_real *xyz, int nu, int nv, int nw, pde_real rho,
                      pde_real *mass, pde_real *signed_volume, pde_real *fold)
{
    if (xyz == NULL || mass == NULL || !sizes_ok(nu, nv, nw) || !(rho >= PDE_R(0))) {
        return PDE_EINVAL;
    }
    if (!pde_isfinite(rho)) {
        return PDE_EDOM;
    }
    const size_t n = nodes(nu, nv, nw);
    for (size_t p = 0; p < 3 * n; p++) {
        if (!pde_isfinite(xyz[p])) {
            return PDE_EDOM;
        }
    }
    grid g;
    grid_setup(&g, nu, nv, nw);
    /* 3-point Gauss rule on [0, 2] (local node coordinates 0, 1, 2) */
    const pde_real gr = PDE_R(0.7745966692414834);
    const pde_real gp[3] = {PDE_R(1) - gr, PDE_R(1), PDE_R(1) + gr};
    const pde_real gw[3] = {PDE_R(5) / PDE_R(9), PDE_R(8) / PDE_R(9), PDE_R(5) / PDE_R(9)};
    pde_real L[3][3], D[3][3];   /* [gauss point][node] quadratic Lagrange and derivative */
    for (int q = 0; q < 3; q++) {
        const pde_real x = gp[q];
        L[q][0] = PDE_R(0.5) * (x - PDE_R(1)) * (x - PDE_R(2));
        L[q][1] = -x * (x - PDE_R(2));
        L[q][2] = PDE_R(0.5) * x * (x - PDE_R(1));
        D[q][0] = x - PDE_R(1.5);
        D[q][1] = PDE_R(2) - PDE_R(2) * x;
        D[q][2] = x - PDE_R(0.5);
    }
    pde_real total = PDE_R(0), total_abs = PDE_R(0);
    for (int K = 0; K < nw / 2; K++) {
        for (int J = 0; J < nv / 2; J++) {
            for (int I = 0; I < nu / 2; I++) {
                /* the 27 nodes relative to the first (det J needs differences only,
                 * and float keeps its digits for them) */
                pde_real node[3][3][3][3];
                const pde_real *o = xyz + 3 * IDX(&g, 2 * I, 2 * J, 2 * K);
                for (int c = 0; c < 3; c++) {
                    for (int b = 0; b < 3; b++) {
                        const int j = (2 * J + b) % nv;
                        for (int a = 0; a < 3; a++) {
                            const pde_real *X = xyz + 3 * IDX(&g, 2 * I + a, j, 2 * K + c);
                            for (int d = 0; d < 3; d++) {
                                node[c][b][a][d] = X[d] - o[d];
                            }
                        }
                    }
                }
                pde_real block = PDE_R(0);
                for (int qc = 0; qc < 3; qc++) {
                    for (int qb = 0; qb < 3; qb++) {
                        for (int qa = 0; qa < 3; qa++) {
                            pde_real Ju[3] = {0, 0, 0}, Jv[3] = {0, 0, 0}, Jw[3] = {0, 0, 0};
                            for (int c = 0; c < 3; c++) {
                                for (int b = 0; b < 3; b++) {
                                    for (int a = 0; a < 3; a++) {
                                        const pde_real *X = node[c][b][a];
                                        const pde_real wu = D[qa][a] * L[qb][b] * L[qc][c];
                                        const pde_real wv = L[qa][a] * D[qb][b] * L[qc][c];
                                        const pde_real ww = L[qa][a] * L[qb][b] * D[qc][c];
                                        for (int d = 0; d < 3; d++) {
                                            Ju[d] += wu * X[d];
                                            Jv[d] += wv * X[d];
                                            Jw[d] += ww * X[d];
                                        }
                                    }
                                }
                            }
                            const pde_real det =
                                Ju[0] * (Jv[1] * Jw[2] - Jv[2] * Jw[1]) -
                                Ju[1] * (Jv[0] * Jw[2] - Jv[2] * Jw[0]) +
                                Ju[2] * (Jv[0] * Jw[1] - Jv[1] * Jw[0]);
                            block += gw[qa] * gw[qb] * gw[qc] * det;
                        }
                    }
                }
                total += block;
                total_abs += pde_fabs(block);
            }
        }
    }
    if (!(pde_fabs(total) > PDE_R(0)) || !pde_isfinite(total)) {
        return PDE_EDEGEN;
    }
    *mass = rho * pde_fabs(total);
    if (signed_volume != NULL) {
        *signed_volume = total;
    }
    if (fold != NULL) {
        *fold = total_abs / pde_fabs(total) - PDE_R(1);
    }
    return 0;
}
