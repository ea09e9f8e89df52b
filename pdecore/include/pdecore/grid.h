/*
 * pdecore/grid: discrete Laplace and biharmonic operators on labelled grids (the 3D data
 * paper, section 2.2), for smoothing and filling depth maps and for the wound lid: the
 * healthy skin continued across the wound by biharmonic interpolation.
 *
 * A grid is a caller's array of samples (pde_real, or Q16.16 int32_t) with one label per
 * sample:
 *   PDE_GRID_KNOWN    a boundary value: read, never written
 *   PDE_GRID_UNKNOWN  solved for (inpainting) or updated (smoothing)
 *   PDE_GRID_OUTSIDE  not part of the problem: never read, never written
 * Samples beyond the grid's edge count as OUTSIDE.
 *
 * ---- The operators --------------------------------------------------------------------
 *
 * Harmonic: the paper's mask (1/4)[0 1 0; 1 . 1; 0 1 0], written as the 5-point graph
 * Laplacian   (L u)_i = deg_i u_i - sum of u_n over the active 4-neighbours n of i,
 * where "active" means KNOWN or UNKNOWN and deg_i is their count (4 inside the region).
 *
 * Biharmonic: the operator A = L^T L, i.e. (A u)_i = deg_i (L u)_i - sum over active
 * 4-neighbours k of (L u)_k. Where the 12 samples within L1 distance 2 of i are all
 * active, this is exactly the paper's 13-point stencil
 *        .  .  1  .  .
 *        .  2 -8  2  .
 *        1 -8 20 -8  1        (A u)_i = 20 u_i - 8 sum(N4) + 2 sum(diagonals) + sum(N at 2)
 *        .  2 -8  2  .
 *        .  .  1  .  .
 * and the averaging update u_i = (8 sum(N4) - 2 sum(diag) - sum(dist 2)) / 20 is A u = 0
 * solved for u_i. (The paper prints the mask with the opposite sign; this is the sign
 * that makes A positive definite and the update an average.)
 *
 * Border and outside samples: a missing (OUTSIDE or off-grid) neighbour is dropped from
 * the graph Laplacian, which is the homogeneous Neumann condition of a cell-centred
 * grid; A = L^T L then carries the natural (free) boundary conditions of the energy
 * sum_k (L u)_k^2 over the active samples k. Consequences the caller can rely on:
 *  - An UNKNOWN sample with two rings of KNOWN samples around it (every sample within
 *    L1 distance 2 active) gets the plain 13-point equation: value and slope are clamped.
 *    This is the lid's case. With one ring, or next to OUTSIDE, the free condition
 *    applies there instead (the surface continues with zero "bending" across the edge).
 *  - The inpainting problem has a unique solution exactly when every 4-connected set of
 *    UNKNOWN samples has at least one KNOWN 4-neighbour; otherwise it is refused.
 *  - Cubic polynomials (biharmonic) and x^2 - y^2, affine functions (harmonic) are
 *    reproduced exactly by the clamped / Dirichlet discrete problems.
 * PDE_GRID_INPAINT_REFUSE_FREE turns the free condition into a refusal (PDE_EUNSUP),
 * for callers that require clamping everywhere.
 *
 * ---- Fixed point -----------------------------------------------------------------------
 *
 * The _fx functions take Q16.16 samples (int32_t, 1.0 = 65536: range [-32768, 32768),
 * resolution 1.5e-5, i.e. 15 nm when samples are millimetres). They accumulate in
 * int64_t, round to nearest (ties away from zero) once per stored result and saturate to
 * [INT32_MIN, INT32_MAX] on store; they use no floating point at all (their Cortex-M0+
 * objects reference no __aeabi_f* or __aeabi_d* routine; `make test` checks it).
 * PDE_GRID_FX_INVALID (INT32_MIN) marks an invalid sample, as NaN does in pde_real.
 *
 * Memory: nothing is allocated. Functions that need scratch memory take
 * `void *work, size_t work_bytes` and have a query, pde_grid_<what>_workspace_size, that
 * returns the bytes needed (0 when its arguments are invalid or there is nothing to do);
 * the caller provides at least that many bytes, aligned to PDE_ALIGN, owns them, and may
 * reuse them as soon as the call returns (no function keeps a pointer into them, except
 * the multigrid hierarchy, which lives in its workspace until the caller reuses it).
 *
 * Stack bound: 12544 bytes for any function declared here, on Cortex-M0+ and M4F: its
 * worst call chain with a margin (`make size` lists each chain; make test checks the
 * bound, scripts/stack.py).
 */
#ifndef PDECORE_GRID_H
#define PDECORE_GRID_H

#include "pdecore/pde.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- labels, views ---------------------------------------------------------------------- */

enum pde_grid_label {
    PDE_GRID_KNOWN = 0,
    PDE_GRID_UNKNOWN = 1,
    PDE_GRID_OUTSIDE = 2
};

enum pde_grid_op {
    PDE_GRID_HARMONIC = 1,   /* L u = 0   (Laplace) */
    PDE_GRID_BIHARMONIC = 2  /* L^T L u = 0 (the 13-point biharmonic) */
};

/* A labelled grid of pde_real samples over caller memory. Sample (x, y), 0 <= x < width,
 * 0 <= y < height, is data[y * stride + x * step]; its label is label[y * label_stride + x].
 * step = 1 for a plain array; step = 3 and data = xyz + c (c = 0, 1, 2) select channel c
 * of interleaved X, Y, Z. Requirements (else PDE_EINVAL): width, height >= 1, step >= 1,
 * stride >= (width - 1) * step + 1, label_stride >= width, data and label non-NULL.
 * The grid does not own its memory; functions write only data, and only at the samples
 * their comment says. */
typedef struct pde_grid {
    pde_real *data;
    int width;
    int height;
    int stride;              /* elements between the starts of two rows */
    int step;                /* elements between neighbouring samples of a row */
    const uint8_t *label;    /* enum pde_grid_label per sample; other values: PDE_EINVAL */
    int label_stride;        /* bytes between the starts of two label rows */
} pde_grid;

/* The same in Q16.16. */
typedef struct pde_grid_fx {
    int32_t *data;
    int width;
    int height;
    int stride;
    int step;
    const uint8_t *label;
    int label_stride;
} pde_grid_fx;

#define PDE_GRID_FX_ONE 65536
#define PDE_GRID_FX_INVALID INT32_MIN

/* Q16.16 <-> pde_real, for callers and tests (pde_real code only, not in grid_fx.c).
 * pde_grid_to_fx rounds to nearest and saturates; NaN gives PDE_GRID_FX_INVALID. */
int32_t pde_grid_to_fx(pde_real v);
pde_real pde_grid_from_fx(int32_t q);

/* ---- smoothing ----------------------------------------------------------------------------
 *
 * `steps` damped Jacobi steps of the paper's averaging update on the UNKNOWN samples
 * (the region), the KNOWN samples held fixed, OUTSIDE ignored:
 *     u_i <- u_i - omega (A u)_i / d_i          (all i updated from the previous step)
 * Harmonic: d_i = deg_i, so u_i moves by omega towards the mean of its active
 * neighbours; 0 < omega <= 1.
 * Biharmonic: d_i = 20 where the 13-point stencil is complete, which is the paper's update
 * u_i <- u_i + omega (average_i - u_i); elsewhere d_i = (5/16) G_i with
 * G_i = 2 deg_i^2 + 2 sum over active neighbours k of deg_k (G = 64, d = 20 inside), the
 * Gershgorin bound that keeps every eigenvalue of A / d in (0, 3.2]. So the update
 * contracts for 0 < omega < 0.625 = 2 / 3.2, on any region shape; omega >= 0.625 is
 * refused (undamped, the paper's update diverges: spectral radius 2.2 at 31^2).
 * A sample with no active neighbour is left as it is.
 *
 * The update runs row by row over a ring of 5 saved rows, so the workspace is
 * 5 (width + 4) samples and labels whatever the region's size.
 */

/* Workspace bytes for pde_grid_smooth on a grid `width` samples wide (0 if width < 1). */
size_t pde_grid_smooth_workspace_size(int width);

/* Returns 0; PDE_EINVAL (bad grid, op, omega outside its range, steps < 0, bad label);
 * PDE_ENOSPC (workspace too small); PDE_EDOM (a sample the update reads is not finite:
 * checked before anything is written). steps = 0 or no UNKNOWN sample: nothing changes. */
int pde_grid_smooth(const pde_grid *g, int op, pde_real omega, int steps,
                    void *work, size_t work_bytes);

/* Workspace bytes for pde_grid_smooth_fx. */
size_t pde_grid_smooth_fx_workspace_size(int width);

/* pde_grid_smooth in Q16.16. omega_q16 = omega * 65536 with the same ranges
 * (biharmonic: 1..40959, harmonic: 1..65536).
 * Scaling and overflow: (A u)_i is accumulated exactly in int64 (|A u| <= 64 * 2^31);
 * the step delta = -(A u)_i * omega_q16 * 16 / (5 G_i * 65536) (biharmonic) or
 * -(L u)_i * omega_q16 / (deg_i * 65536) (harmonic) is formed exactly in int64
 * (|numerator| < 2^58) and rounded once to nearest; u_i + delta saturates to int32.
 * So each step adds at most 0.5 LSB of rounding per sample. Stated: against
 * pde_grid_smooth on the same input (converted exactly), the largest difference after k
 * steps stays within k/2 + 1 LSB (biharmonic omega <= 0.5, harmonic omega <= 0.8;
 * measured 0.5, 1.0, 1.5 LSB after 1, 4, 16 biharmonic steps, test_grid_fx.c). Against
 * a float build with samples of magnitude M the float path itself rounds by about
 * M * 2^-24 per step (0.4 LSB at M = 100): add that. PDE_GRID_FX_INVALID among the samples read:
 * PDE_EDOM. Returns as pde_grid_smooth. */
int pde_grid_smooth_fx(const pde_grid_fx *g, int op, int32_t omega_q16, int steps,
                       void *work, size_t work_bytes);

/* ---- inpainting ---------------------------------------------------------------------------
 *
 * Solves L u = 0 (harmonic) or A u = 0 (biharmonic) at the UNKNOWN samples, the KNOWN
 * samples giving the boundary values (for A, two rings of them clamp value and slope;
 * see "Border and outside samples" above for anything else). A KNOWN sample that is not
 * finite is, by default, treated as UNKNOWN and filled too (a lid's clamping ring with
 * dropouts): the caller's label map is never modified.
 *
 * The solver is geometric multigrid over the unknowns only: rows of consecutive unknowns
 * are the unit of every loop, the grid around them is never swept. Level l holds the
 * samples (2^l I, 2^l J) of the labels. Smoothing is lexicographic Gauss-Seidel (forward
 * before, backward after the coarse correction, so the cycle is symmetric).
 *  - Harmonic: bilinear transfers, Galerkin coarse operators P^T A P (3 x 3), V-cycles.
 *  - Biharmonic: cubic transfers (-1 9 9 -1)/16 (bilinear ones lose their rate on a
 *    fourth-order operator, docs/pdecore-grid.md) and coarse operators by an energy partition: the
 *    energy sum (L e)^2 is split between coarse sites with bilinear hat weights; deep
 *    inside the region a site's share is 4^-l (L_H e)^2, i.e. the plain 13-point scaled
 *    by 4^-l, which Gauss-Seidel smooths well; near the boundary it stays the exact
 *    Galerkin product, which sees the boundary where it really is and not where the
 *    coarse grid would put it (re-discretised coarse operators over- or under-correct
 *    next to boundaries that do not fall on coarse nodes, and the cycle then diverges).
 *    Every term is a weighted square, so every level is symmetric positive definite.
 *    W-cycles: a V-cycle's rate still degrades with depth next to such boundaries.
 *  - Next to a free edge (an unknown beside OUTSIDE or the grid's edge) the
 *    interpolation turns one-sided (cubic -> quadratic -> linear -> constant) instead of
 *    reading missing coarse nodes as 0, so constants stay representable there; OUTSIDE
 *    behind known samples is read as 0 (the error vanishes there anyway).
 *  - The coarsest level (<= 64 unknowns, or where coarsening runs out) is factored by
 *    banded Cholesky, or relaxed by 8 symmetric sweeps when that would be too large.
 *  - By default each cycle preconditions a conjugate-gradient step. Convergence is
 *    judged on the true residual |b - A u|_2 / |b|_2 over the unknowns (b the known
 *    samples' contribution): conjugate gradients restart when their recursive residual
 *    drifted; a breakdown (rounding on a nearly singular problem in float) ends the
 *    solve with PDE_ECONV and the last, finite iterate.
 * Measured (tests/pdecore/test_grid.c, docs/pdecore-grid.md): cycles to 1e-6 for a
 * square of n^2 unknowns, n = 32, 128, 512: biharmonic 8, 8, 8 (0.16 per cycle; plain
 * W-cycles 11, 11, 11 at 0.27); harmonic 5, 5, 6 (0.05-0.06; plain V 7, 7, 8 at 0.13-0.15).
 * Rounding floor: about 64 eps |u| / |b|; in float 1e-5 is reachable for clamped
 * regions, 1e-4 for a plate clamped along one edge only.
 */

enum pde_grid_accel {
    PDE_GRID_PCG = 0,    /* V-cycle-preconditioned conjugate gradients (default) */
    PDE_GRID_VCYCLE = 1  /* plain V-cycles: u <- u + V(b - A u) */
};

enum pde_grid_transfer {
    PDE_GRID_TRANSFER_AUTO = 0,  /* cubic for the biharmonic, bilinear for the harmonic */
    PDE_GRID_LINEAR = 1,
    PDE_GRID_CUBIC = 3
};

enum pde_grid_flags {
    /* Refuse (PDE_EUNSUP) when an UNKNOWN sample's stencil meets an OUTSIDE or off-grid
     * sample, instead of applying the free condition there. */
    PDE_GRID_INPAINT_REFUSE_FREE = 1,
    /* Refuse (PDE_EDOM) a non-finite KNOWN sample instead of filling it. */
    PDE_GRID_INPAINT_REFUSE_NONFINITE = 2,
    /* Start from the caller's values at the UNKNOWN samples where they are finite (a
     * previous solution, say); otherwise from the mean of the known samples next to the
     * region. */
    PDE_GRID_INPAINT_USE_GUESS = 4
};

/* The solver's parameters. A zero field means its default; a NULL pointer means every
 * default (the biharmonic). Start from `pde_grid_inpaint_params p = {0};` and set what
 * differs. */
typedef struct pde_grid_inpaint_params {
    int op;             /* enum pde_grid_op; 0: PDE_GRID_BIHARMONIC */
    pde_real tol;       /* relative residual to reach, > 0; 0: 1e-6 (double), 1e-5
                         * (float: about 64 FLT_EPSILON |u| / |b| is the rounding floor) */
    int max_cycles;     /* V-cycles allowed, >= 1; 0: 40 */
    int sweeps;         /* Gauss-Seidel sweeps before and after each coarse correction,
                         * 1..8; 0: 1 (harmonic), 2 (biharmonic) */
    int cycle;          /* coarse cycles per level: 1 = V-cycle, 2 = W-cycle; 0:
                         * 1 (harmonic), 2 (biharmonic: the V-cycle's rate degrades with
                         * depth next to boundaries off the coarse grid, the W-cycle's
                         * does not; docs/pdecore-grid.md) */
    int accel;          /* enum pde_grid_accel; 0: PDE_GRID_PCG */
    int transfer;       /* enum pde_grid_transfer; 0: PDE_GRID_TRANSFER_AUTO */
    unsigned flags;     /* enum pde_grid_flags, or-ed; 0: none */
} pde_grid_inpaint_params;

/* Sets *p to {.op = op}: every other field its default (kept for callers that spell it). */
void pde_grid_inpaint_defaults(pde_grid_inpaint_params *p, int op);

/* Why a call was refused (pde_grid_report.why). */
enum pde_grid_why {
    PDE_GRID_WHY_NONE = 0,
    PDE_GRID_WHY_ARGUMENT,      /* PDE_EINVAL: a bad grid or parameter */
    PDE_GRID_WHY_LABEL,         /* PDE_EINVAL: a label byte other than 0, 1, 2 (at x, y) */
    PDE_GRID_WHY_NO_KNOWN,      /* PDE_ESINGULAR: the 4-connected set of unknowns through
                                 * (x, y) has no KNOWN 4-neighbour (all of the grid unknown,
                                 * or an island enclosed by OUTSIDE): no unique solution */
    PDE_GRID_WHY_FREE,          /* PDE_EUNSUP: REFUSE_FREE and the stencil at (x, y) meets
                                 * an OUTSIDE or off-grid sample */
    PDE_GRID_WHY_NONFINITE,     /* PDE_EDOM: REFUSE_NONFINITE and KNOWN (x, y) is not finite */
    PDE_GRID_WHY_TOO_LARGE,     /* PDE_ERANGE: the region's window exceeds 2^30 samples */
    PDE_GRID_WHY_WORKSPACE,     /* PDE_ENOSPC */
    PDE_GRID_WHY_NOT_CONVERGED  /* PDE_ECONV: tol not reached in max_cycles */
};

typedef struct pde_grid_report {
    int why;                /* enum pde_grid_why */
    int x, y;               /* where, for LABEL, NO_KNOWN, FREE, NONFINITE; else -1 */
    int n_unknown;          /* unknowns solved for (promoted non-finite ones included) */
    int n_promoted;         /* non-finite KNOWN samples treated as UNKNOWN */
    int n_free;             /* unknowns whose stencil met OUTSIDE or the grid's edge */
    int levels;             /* multigrid levels used */
    int cycles;             /* V-cycles done */
    pde_real rel_residual;  /* at the end */
    pde_real rate;          /* geometric mean of the residual reduction per cycle */
    size_t work_used;         /* workspace bytes the hierarchy took (<= the query's bound) */
} pde_grid_report;

/* Workspace bytes for pde_grid_inpaint on this grid and these parameters (p NULL: the
 * defaults; it scans the labels, and the data for non-finite known samples, in
 * O(width * height)). 0 when there is nothing to solve, and when pde_grid_inpaint would
 * refuse the arguments (it then returns why: PDE_EINVAL, PDE_EDOM for REFUSE_NONFINITE,
 * PDE_ERANGE). The size is a worst-case bound: about
 * (6 + 1/3) sizeof(pde_real) + 2 bytes per sample of the unknowns' bounding box padded
 * by 6, 8 bytes per unknown, and room for every coarse row to be stored in full (about
 * 130 sizeof(pde_real) per unknown / 4 at level 1 for the biharmonic). The hierarchy
 * usually stores far fewer rows: rep->work_used says how much was taken (a 193k-unknown
 * lid: 19 MB of a 72 MB bound in double). */
size_t pde_grid_inpaint_workspace_size(const pde_grid *g, const pde_grid_inpaint_params *p);

/* A workspace bound for pde_grid_inpaint on any labels of a width x height grid (every
 * sample unknown: the most a problem of that window can need), for a caller that must
 * size its workspace before its labels exist. 0 for bad arguments. */
size_t pde_grid_inpaint_workspace_bound(int width, int height, const pde_grid_inpaint_params *p);

/* Fills the UNKNOWN samples of g (and the non-finite KNOWN ones, unless refused) with the
 * solution. p NULL: the defaults. rep may be NULL. The labels and the solution are shared by nothing: to fill
 * X, Y and Z, call it once per channel (data = xyz + c, step = 3). Returns:
 *   0              solved to p->tol (also when there is no unknown: nothing written)
 *   PDE_ECONV      not within tol after max_cycles: the last iterate IS written, and
 *                  rep->rel_residual says how far it got
 *   PDE_EINVAL, PDE_ESINGULAR, PDE_EUNSUP, PDE_EDOM, PDE_ERANGE, PDE_ENOSPC: refused,
 *                  nothing written; rep->why and rep->x, y say why and where.
 * work: PDE_ALIGN-aligned; pde_grid_inpaint_workspace_size bytes always suffice (the same
 * grid and parameters as the query); fewer may, down to rep->work_used of an earlier call
 * on the same labels, else PDE_ENOSPC. */
int pde_grid_inpaint(const pde_grid *g, const pde_grid_inpaint_params *p,
                     void *work, size_t work_bytes, pde_grid_report *rep);

/* ---- multigrid building blocks ------------------------------------------------------------
 *
 * The hierarchy pde_grid_inpaint solves on, exposed so that its kernels can be checked
 * against each other (pde_real against Q16.16) and used for other cycles. A hierarchy
 * lives at the start of its workspace and holds, per level l, a window of samples in
 * level coordinates (level sample (I, J) = grid sample (2^l I, 2^l J)) with three
 * arrays e (iterate/correction), f (right-hand side) and res (residual), all zero off
 * the unknowns. Level 0's operator is the one above with every non-UNKNOWN sample read
 * as 0 (the error equation: KNOWN = 0 Dirichlet, OUTSIDE = free); coarser levels carry
 * the operators described under inpainting. The Q16.16 hierarchy is built in integer
 * arithmetic (exact int64 sums, one rounding per stored coefficient), so its coarse
 * operators match the pde_real ones to about 2^-16 relative.
 */

#define PDE_GRID_MAXLEV 16

enum pde_grid_type {
    PDE_GRID_REAL = 0,  /* arrays of pde_real */
    PDE_GRID_FX = 1     /* arrays of int32_t (Q16.16, or any fixed scaling) */
};

typedef struct pde_grid_mg pde_grid_mg;

/* What one level looks like. Element (i, j) of e, f, res and label is at
 * [j * stride + i] and is level sample (x0 + i, y0 + j). label bits 0-1 hold the
 * level's labels. */
typedef struct pde_grid_level {
    int x0, y0, width, height, stride;
    int n_unknown;
    const uint8_t *label;
    void *e, *f, *res;     /* pde_real * or int32_t *, per the hierarchy's type */
} pde_grid_level;

/* Workspace bytes for a hierarchy of `type` on these labels (data is not read: there is
 * no promotion). transfer as in pde_grid_inpaint_params. An upper bound: the stored rows
 * are sized for the worst case. 0 when there is no unknown or the arguments are refused
 * (pde_grid_mg_init then says why: PDE_EEMPTY, PDE_EINVAL, PDE_ERANGE). */
size_t pde_grid_mg_workspace_size(const uint8_t *label, int width, int height, int label_stride,
                                  int op, int type, int transfer);

/* Builds a pde_real hierarchy in work (coarse operators included); *mg points into work.
 * Returns 0, PDE_EINVAL, PDE_EEMPTY (no unknown), PDE_ENOSPC, PDE_ERANGE, PDE_ESINGULAR
 * (a set of unknowns with no known neighbour). */
int pde_grid_mg_init(const uint8_t *label, int width, int height, int label_stride, int op,
                     int transfer, void *work, size_t work_bytes, pde_grid_mg **mg);

/* The same as a Q16.16 hierarchy, built in integer arithmetic: coarse rows are stored in
 * units of 2^-U (U = 18 at level 1, then 2 more per level up to 30, biharmonic; 18,
 * harmonic), each rounded once from its exact int64 value. */
int pde_grid_mg_init_fx(const uint8_t *label, int width, int height, int label_stride, int op,
                        int transfer, void *work, size_t work_bytes, pde_grid_mg **mg);

int pde_grid_mg_levels(const pde_grid_mg *mg);
/* Fills *out for 0 <= level < pde_grid_mg_levels. Returns 0 or PDE_EINVAL. */
int pde_grid_mg_level(const pde_grid_mg *mg, int level, pde_grid_level *out);

/* pde_real hierarchies (PDE_GRID_REAL). Each returns 0 or PDE_EINVAL (wrong type or
 * level).
 * smooth:   `sweeps` Gauss-Seidel sweeps of A e = f over the level's unknowns, in
 *           row-major order, or its reverse if backward;
 * residual: res = f - A e at the unknowns;
 * restrict: f(level + 1) = R res(level), e(level + 1) = 0, with R = P^T and no scaling
 *           (the coarse operators are the ones described under inpainting: Galerkin
 *           products near boundaries, the energy partition's 4^-l-scaled 13-point deep
 *           inside, both consistent with R = P^T);
 * prolong:  e(level) += P e(level + 1), P the cubic or bilinear interpolation, at the
 *           level's unknowns. */
int pde_grid_mg_smooth(pde_grid_mg *mg, int level, int sweeps, bool backward);
int pde_grid_mg_residual(pde_grid_mg *mg, int level);
int pde_grid_mg_restrict(pde_grid_mg *mg, int level);
int pde_grid_mg_prolong(pde_grid_mg *mg, int level);

/* The same kernels on PDE_GRID_FX hierarchies, in integer arithmetic.
 * Scaling and overflow: the arrays hold any common fixed-point scaling (Q16.16 for
 * values); sums are exact in int64, each stored result is rounded once to nearest and
 * saturated to int32.
 *  smooth_fx:   e_i = round((f_i + 8 sum N4 - 2 sum diag - sum dist2) / 20) where the
 *               13-point stencil is complete, e_i = round((f_i 2^U - sum a_ij e_j) / a_ii)
 *               with the stored row (units 2^-U) elsewhere; each update rounds by <= 0.5
 *               LSB and later updates read it. Stated: within 8 LSB of the pde_real
 *               kernel after 2 forward + 2 backward sweeps (measured 1.7 LSB).
 *  residual_fx: exact in int64, one rounding, saturated. It amplifies the smoother's
 *               difference by up to the stencil's sum |a_ij| (64 at level 0): stated
 *               within 64 LSB after those sweeps (measured 14 LSB biharmonic, 3 harmonic).
 *  restrict_fx: the sum of (16 w_x)(16 w_y) res over the 5 x 5 (cubic) or 3 x 3 taps,
 *               divided by 256 with one rounding: within 0.5 LSB of the exact transfer of
 *               its input (so within 4 x the input's difference + 1 LSB of the pde_real
 *               kernel, as tested).
 *  prolong_fx:  e += round(sum (16 w_x)(16 w_y) e_coarse / 256): within 0.5 LSB. */
int pde_grid_mg_smooth_fx(pde_grid_mg *mg, int level, int sweeps, bool backward);
int pde_grid_mg_residual_fx(pde_grid_mg *mg, int level);
int pde_grid_mg_restrict_fx(pde_grid_mg *mg, int level);
int pde_grid_mg_prolong_fx(pde_grid_mg *mg, int level);

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_GRID_H */
