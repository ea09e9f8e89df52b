/*
 * pdecore/fit: the robust polynomial surface fit that pdecore uses wherever skin is
 * estimated from samples: the automatic margin's skin height over its plane
 * (pdecore/wound) and the lid's skin annulus in pixel coordinates (pdecore/lid). One
 * fit, so that both mean the same thing by "the skin".
 *
 * The model: z ~ p(u, v) = sum of c[q] u^a v^b over a + b <= degree, the terms degree by
 * degree with u's power first (1, u, v, u^2, uv, v^2, u^3, ...). The caller scales u and
 * v to about [-1, 1] (the normal equations' conditioning depends on it).
 *
 * The fit: iteratively reweighted least squares with Tukey's biweight. The first solve
 * is plain least squares; after each solve the robust scale is
 *     s = max(1.4826 x median |residual|, floor)
 * (the exact median, by selection) and the next solve weights each sample by
 * (1 - r^2)^2 for |r| < 1, 0 otherwise, r = residual / (4.685 s). It stops after
 * `solves` solves, or earlier once s changes by at most `settle` x s between two solves
 * (from the third on). The normal equations are summed in runs of consecutive samples
 * with equal v (moments of u per run, then combined with powers of v), which costs a few
 * operations per sample for samples taken row by row from an image and is the plain
 * per-sample sum otherwise; z is centred on its mean; a ridge at the rounding level
 * (64 x PDE_REAL_EPS x the mean diagonal: 1.4e-14 in double, 7.6e-6 in float) keeps the
 * system definite without biasing it (a ridge of 1e-6 in double moved a limb's lid, and
 * its volume by 0.06%), and pde_linalg_lu solves it.
 *
 * Memory: the samples are the caller's; the workspace holds two reals per sample.
 *
 * Stack bound: 2048 bytes for any function declared here, on Cortex-M0+ and M4F: its
 * worst call chain with a margin (`make size` lists each chain; make test checks the
 * bound, scripts/stack.py).
 */
#ifndef PDECORE_FIT_H
#define PDECORE_FIT_H

#include "pdecore/pde.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PDE_FIT_MAX_DEGREE 4
#define PDE_FIT_MAX_TERMS 15 /* (degree + 1) (degree + 2) / 2 at degree 4 */

typedef struct pde_fit_params {
    int degree;        /* 1..4; 0: 4 */
    int solves;        /* solves at most, >= 1 (the first unweighted); 0: 4 */
    pde_real floor;    /* lower bound of the robust scale, z's units, >= 0 (0: none) */
    pde_real settle;   /* stop once the scale changes by at most this fraction; 0: never
                          (always `solves` solves) */
} pde_fit_params;

typedef struct pde_fit_poly {
    int degree;
    int terms;                     /* (degree + 1) (degree + 2) / 2 */
    pde_real c[PDE_FIT_MAX_TERMS]; /* coefficients, in the term order above */
    pde_real scale;                /* the robust scale after the last solve (floored) */
    int used;                      /* samples with a non-zero weight in the last solve */
    int solves;                    /* solves done */
} pde_fit_poly;

/* Workspace bytes for pde_fit_robust over n samples (0 when n < 1). */
size_t pde_fit_workspace_size(int n);

/* Fits p(u, v) to the n samples (u[k], v[k], z[k]), all finite (the caller selects).
 * params NULL: all defaults. Returns 0 and *out, or
 *   PDE_EINVAL    a NULL pointer, n < terms, a parameter out of range;
 *   PDE_ENOSPC    work_bytes below pde_fit_workspace_size(n);
 *   PDE_EEMPTY    a reweighted solve kept fewer samples than terms;
 *   PDE_ESINGULAR the normal equations are singular (samples on a line, say): a
 *                 pivot of their LU factors is under 4 x the ridge.
 * Nothing is written to *out on failure. */
int pde_fit_robust(const pde_real *u, const pde_real *v, const pde_real *z, int n,
                   const pde_fit_params *params, pde_fit_poly *out, void *work,
                   size_t work_bytes);

/* p(u, v). */
pde_real pde_fit_eval(const pde_fit_poly *f, pde_real u, pde_real v);

/* The fit along a line v = const as a polynomial in u: pa[a] = sum over b of c(a, b)
 * v^b, a = 0..degree (evaluate with pde_fit_eval_row), for evaluating a row of pixels. */
void pde_fit_row(const pde_fit_poly *f, pde_real v, pde_real pa[PDE_FIT_MAX_DEGREE + 1]);
pde_real pde_fit_eval_row(const pde_fit_poly *f, const pde_real pa[PDE_FIT_MAX_DEGREE + 1],
                          pde_real u);

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_FIT_H */
