/*
 * Internal to pdecore's grid module (grid.c, grid_fx.c, grid_level_fx.c): the layout of
 * a multigrid hierarchy in its workspace and the integer-only functions that build its
 * shape. Nothing here is public API; pdecore/grid.h is the manual.
 */
#ifndef PDECORE_GRID_IMPL_H
#define PDECORE_GRID_IMPL_H

#include "pdecore/grid.h"

/* Every level's window extends this many samples beyond the level's share of the
 * unknowns' bounding box, so that no kernel needs a bounds check: the widest coarse
 * stencil (radius 5, cubic transfers), the cubic transfers' reach (3), one spare. */
#define GRID_PAD 6
/* Largest coarse stencil radius (cubic transfers: 4 at level 1, then 5). */
#define GRID_RMAX 5
/* Coarsening stops at a level with at most this many unknowns. */
#define GRID_COARSE_N 64
/* The coarsest level is factored (banded Cholesky, pde_real) when n * (band + 1) stays
 * within this many entries; otherwise it is relaxed by GRID_COARSE_SWEEPS symmetric
 * sweeps. */
#define GRID_CHOL_MAX 65536
#define GRID_COARSE_SWEEPS 8

/* A window label byte: bits 0-1 the label (PDE_GRID_KNOWN/UNKNOWN/OUTSIDE), then flags
 * on unknown samples. */
#define GL_MASK 3u
#define GL_GENERIC 4u  /* level 0: stencil meets an outside sample; coarse: row stored */
#define GL_SHIELD 4u   /* on a coarse OUTSIDE cell: no fine unknown next to it, so the
                        * transfers may read it as zero (it lies behind known samples) */
#define GL_INT 8u      /* biharmonic: an interior site of the energy partition;
                        * harmonic: a regular row (the level's constant stencil) */
#define GL_BNZ 16u     /* the remainder B of the energy partition has a row here */
#define GL_FREET 32u   /* the prolongation stencil of this unknown meets an OUTSIDE
                        * coarse node: one-sided weights (pde_grid__pweights) */
#define GL_CAREFUL 64u /* coarse: the restriction support holds a GL_FREET unknown */
#define GL_MARK 128u   /* scratch mark for the component search */
#define GL_ACTIVE(l) (((l) & GL_MASK) != PDE_GRID_OUTSIDE)
#define GL_UNKNOWN(l) (((l) & GL_MASK) == PDE_GRID_UNKNOWN)
/* a coarse node the transfers may use (OUTSIDE only at a free edge is not) */
#define GL_TACTIVE(l) (GL_ACTIVE(l) || ((l) & GL_SHIELD))

/* A run: consecutive unknowns of one window row with equal GL_GENERIC flag. len's top
 * byte holds the flag. */
typedef struct grid_run {
    int32_t off;
    int32_t len_flags;
} grid_run;
#define GRUN_LEN(r) ((int)((r).len_flags & 0xFFFFFF))
#define GRUN_FLAGS(r) ((unsigned)((r).len_flags >> 24))

/* The row offsets of a stencil (elements from the centre row to rows -2, -1, +1, +2):
 * a level window has uniform rows, the smoothing ring buffer does not. */
typedef struct grid_rows {
    ptrdiff_t m2, m1, p1, p2;
} grid_rows;

static inline grid_rows grid_rows_uniform(ptrdiff_t s)
{
    grid_rows r = { -2 * s, -s, s, 2 * s };
    return r;
}

/* What one scan of the labels (and data, for non-finite known samples) finds. */
typedef struct grid_scan {
    int width, height;           /* the grid */
    int n_unknown;               /* effective unknowns (promoted ones included) */
    int n_promoted;              /* known samples that were not finite */
    int bx0, by0, bx1, by1;      /* bounding box of the effective unknowns, inclusive */
    int count[PDE_GRID_MAXLEV];  /* unknowns at x, y both multiples of 2^level */
    int bad_x, bad_y;            /* where a bad label or refused sample was */
} grid_scan;

void pde_grid__scan_init(grid_scan *s, int width, int height);

/* Records one effective unknown at (x, y). */
static inline void grid_scan_add(grid_scan *s, int x, int y)
{
    if (s->n_unknown == 0) {
        s->bx0 = s->bx1 = x;
        s->by0 = s->by1 = y;
    } else {
        if (x < s->bx0) { s->bx0 = x; }
        if (x > s->bx1) { s->bx1 = x; }
        if (y < s->by0) { s->by0 = y; }
        if (y > s->by1) { s->by1 = y; }
    }
    s->n_unknown++;
    unsigned m = (unsigned)(x | y);
    s->count[0]++;
    for (int l = 1; l < PDE_GRID_MAXLEV && (m & ((1u << l) - 1u)) == 0u; l++) {
        s->count[l]++;
    }
}

/* One level of the hierarchy. Level coordinates: sample (I, J) of level l is sample
 * (2^l I, 2^l J) of the grid. Window element (i, j) is level sample (ox + i, oy + j). */
typedef struct grid_level {
    int ox, oy, w, h;       /* window origin (level coordinates) and size; stride = w */
    int n;                  /* unknowns at this level */
    int nruns;
    int n_generic;          /* level 0: unknowns whose stencil meets OUTSIDE */
    int nexp;               /* coarse: stored rows */
    int rad;                /* stencil radius: level 0 the operator's, else the rows' */
    int units;              /* stored rows are in units of 2^-units (0 for pde_real) */
    uint8_t *lab;           /* w * h */
    grid_run *runs;         /* nruns, row-major */
    int32_t *idx;           /* coarse: w * h, element offset of an unknown's stored row */
    void *stc;              /* coarse: the stored rows (grid_kern.inc, GK(row_elems)) */
    void *pure;             /* harmonic coarse: the 3 x 3 stencil of rows not stored */
    void *e, *f, *res;      /* w * h elements each (pde_real or int32_t) */
    ptrdiff_t d[(2 * GRID_RMAX + 1) * (2 * GRID_RMAX + 1)]; /* offsets of the rad stencil */
} grid_level;

static inline int grid_ns(int rad)
{
    return (2 * rad + 1) * (2 * rad + 1);
}

struct pde_grid_mg {
    int op;                 /* PDE_GRID_HARMONIC or PDE_GRID_BIHARMONIC */
    int type;               /* PDE_GRID_REAL or PDE_GRID_FX */
    int esize;              /* bytes per element */
    int prolong;            /* PDE_GRID_LINEAR or PDE_GRID_CUBIC */
    int ep;                 /* coarse operators by energy partition (biharmonic) */
    int nlev;
    int coarse_chol;        /* 1: coarsest level factored; 0: relaxed */
    int nc, bw;             /* coarsest: unknowns and band width (factored case) */
    int32_t *cidx;          /* coarsest: window map to compact index (factored case) */
    void *chol;             /* nc * (bw + 1) pde_real, row i holds L[i][i-bw..i] */
    void *x, *p;            /* solver only: level-0 iterate and search direction */
    uint8_t *pool;          /* the workspace's tail, handed out by pde_grid__pool */
    size_t pool_left;
    size_t bytes_used;      /* of the workspace, so far */
    grid_scan scan;
    grid_level lev[PDE_GRID_MAXLEV];
};

/* The hierarchy's shape for one scan. */
typedef struct grid_plan {
    int nlev;
    int coarse_chol;
    int bw_max;                    /* band bound of the coarsest level */
    int rad[PDE_GRID_MAXLEV];      /* stencil radius per level */
    int ox[PDE_GRID_MAXLEV], oy[PDE_GRID_MAXLEV], w[PDE_GRID_MAXLEV], h[PDE_GRID_MAXLEV];
    size_t fixed;                  /* bytes of the arrays laid out by pde_grid__layout */
    size_t bytes;                  /* fixed + the largest pool the build can need */
} grid_plan;

/* Chooses the levels for a scan (n_unknown > 0). solver: also room for x, p and the
 * coarsest factor. Returns 0 or PDE_ERANGE (a window too large for 32-bit offsets). */
int pde_grid__plan_make(const grid_scan *s, int op, int type, int prolong, int solver,
                   grid_plan *pl);

/* Carves the fixed arrays out of work (PDE_ALIGN-aligned, work_bytes >= pl->fixed), zeroes
 * them, and makes the rest the pool. Labels are left for pde_grid__build0. */
void pde_grid__layout(pde_grid_mg *mg, const grid_plan *pl, const grid_scan *s, int op, int type,
                 int prolong, int solver, void *work, size_t work_bytes);

/* Takes n bytes (PDE_ALIGN-aligned) from the pool, or NULL when it is too small. */
void *pde_grid__pool(pde_grid_mg *mg, size_t n);
/* Gives back the unused end of the last pde_grid__pool(mg, bytes) block, of which `used`
 * bytes are kept. */
void pde_grid__pool_shrink(pde_grid_mg *mg, size_t bytes, size_t used);

/* After level 0's labels are filled (bits 0-1 only, OUTSIDE off the grid): the coarse
 * labels, level 0's flags (GL_GENERIC, GL_INT) and runs. Returns 0, or PDE_ESINGULAR with
 * *where_x, *where_y at a level-0 unknown of a 4-connected set with no known neighbour. */
int pde_grid__build0(pde_grid_mg *mg, int *where_x, int *where_y);

/* The runs of a level from its labels (split where GL_GENERIC changes). */
void pde_grid__make_runs(grid_level *L);

/* idx over L's window: running index (run order) of the unknowns whose label has any bit
 * of mask (mask 0: every unknown), else -1. Returns the count. */
int pde_grid__index(const grid_level *L, int32_t *idx, unsigned mask);

/* The arguments of a hierarchy query or init are in range. */
static inline bool grid_mg_args_ok(const uint8_t *label, int width, int height, int label_stride,
                                   int op, int type, int transfer)
{
    return label != NULL && width >= 1 && height >= 1 && label_stride >= width &&
           (op == PDE_GRID_HARMONIC || op == PDE_GRID_BIHARMONIC) &&
           (type == PDE_GRID_REAL || type == PDE_GRID_FX) &&
           (transfer == PDE_GRID_TRANSFER_AUTO || transfer == PDE_GRID_LINEAR ||
            transfer == PDE_GRID_CUBIC);
}
/* Stored-row units of level l (Q16.16 hierarchies). */
static inline int grid_units_fx(int op, int l)
{
    if (l == 0) {
        return 0;
    }
    if (op == PDE_GRID_HARMONIC) {
        return 18;
    }
    return 16 + 2 * l < 30 ? 16 + 2 * l : 30;
}

/* PDE_GRID_TRANSFER_AUTO resolved for op */
static inline int grid_transfer(int op, int transfer)
{
    if (transfer != PDE_GRID_TRANSFER_AUTO) {
        return transfer;
    }
    return op == PDE_GRID_BIHARMONIC ? PDE_GRID_CUBIC : PDE_GRID_LINEAR;
}

/* The prolongation's fine radius, and its 1D weights in sixteenths at fine offset d
 * from a coarse node (0 where it does not reach). */
static inline int grid_prolong_radius(int prolong)
{
    return prolong == PDE_GRID_CUBIC ? 3 : 1;
}
static inline int grid_pw(int prolong, int d)
{
    if (d < 0) {
        d = -d;
    }
    if (prolong == PDE_GRID_CUBIC) {
        return d == 0 ? 16 : (d == 1 ? 9 : (d == 3 ? -1 : 0));
    }
    return d == 0 ? 16 : (d == 1 ? 8 : 0);
}

/* The prolongation weights of fine unknown (X, Y) (level coordinates of F) from the
 * coarse level C: up to 16 coarse window offsets and weights in 1/256. Per axis the
 * standard rule, made one-sided where a coarse node is OUTSIDE: cubic (-1 9 9 -1) ->
 * quadratic (6 12 -2) or (-2 12 6) -> linear (8 8) -> constant (16); every weight stays
 * dyadic, so fixed point is exact. Interpolation first along coarse rows, then across
 * the rows that gave a value. Returns the count (0: no active coarse node). */
int pde_grid__pweights(const grid_level *F, const grid_level *C, int prolong, int X, int Y,
                  int32_t *off, int *w);

/* Element pointer arithmetic on a level's arrays. */
static inline ptrdiff_t grid_off(const grid_level *L, int i, int j)
{
    return (ptrdiff_t)j * L->w + i;
}

/* division rounded to nearest, ties away from zero (d > 0) */
static inline int64_t grid_div_round(int64_t a, int64_t d)
{
    return a >= 0 ? (a + d / 2) / d : -((-a + d / 2) / d);
}

static inline int32_t grid_sat32(int64_t a)
{
    return a > INT32_MAX ? INT32_MAX : (a < INT32_MIN ? INT32_MIN : (int32_t)a);
}

#endif
