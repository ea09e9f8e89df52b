/*
 * Small dense linear algebra for pdecore: LU with partial pivoting, solves, inverses,
 * the 1-norm condition number, Householder least squares, and Gauss-Legendre rules.
 * Meant for the small systems geometry needs (4x4 Bloor-Wilson blocks, fits with tens
 * of unknowns): O(n^3), no blocking.
 *
 * Matrices are row-major: element (i, j) of an n-column matrix with leading dimension
 * ld (ld >= columns) is a[i * ld + j]. Every buffer belongs to the caller; nothing is
 * kept between calls. Sizes are checked: n >= 1, ld >= columns, n <= PDE_LINALG_MAX_N.
 *
 * Stack bound: 512 bytes for any function declared here, on Cortex-M0+ and M4F: its
 * worst call chain with a margin (`make size` lists each chain; make test checks the
 * bound, scripts/stack.py).
 */
#ifndef PDECORE_LINALG_H
#define PDECORE_LINALG_H

#include "pdecore/pde.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The largest order (or column count) these routines accept: they are for small
 * systems, and index arithmetic stays within int. */
#define PDE_LINALG_MAX_N 1024

/* The most Gauss-Legendre points pde_linalg_gauss_legendre computes. */
#define PDE_LINALG_GL_MAX 64

/* LU factorisation with partial pivoting, in place: on return a holds L (unit lower,
 * below the diagonal) and U (on and above it) of P A = L U, and piv[i] is the row of
 * the original matrix that became row i's pivot row at step i (LAPACK's ipiv, 0-based).
 * piv has n entries.
 * Returns 0; PDE_EINVAL for bad sizes or NULL; PDE_EDOM when a is not finite;
 * PDE_ESINGULAR when a pivot is zero or below n * eps * max|a_ij| (numerically
 * singular). On PDE_ESINGULAR, a and piv hold a partial factorisation. */
int pde_linalg_lu(int n, pde_real *a, int lda, int *piv);

/* Solves A X = B with the factorisation from pde_linalg_lu, in place: b is n x nrhs
 * with leading dimension ldb and holds X on return. Cannot fail on valid input;
 * returns PDE_EINVAL for bad sizes or NULL. */
int pde_linalg_lu_solve(int n, const pde_real *lu, int lda, const int *piv,
                        pde_real *b, int nrhs, int ldb);

/* Bytes of workspace pde_linalg_inverse needs for n x n (n*n pde_real and n ints);
 * 0 for n out of range. */
size_t pde_linalg_inverse_workspace_size(int n);

/* inv = A^-1 (n x n, leading dimension ldi; may not alias a). work: caller scratch of
 * work_bytes >= pde_linalg_inverse_workspace_size(n), PDE_ALIGN-aligned. Returns 0,
 * PDE_EINVAL, PDE_ENOSPC, PDE_EDOM or PDE_ESINGULAR (inv untouched then). */
int pde_linalg_inverse(int n, const pde_real *a, int lda, pde_real *inv, int ldi,
                       void *work, size_t work_bytes);

/* The 1-norm (largest column sum of |a_ij|) of an m x n matrix. Returns 0 for bad
 * sizes or NULL. */
pde_real pde_linalg_norm1(int m, int n, const pde_real *a, int lda);

/* Bytes of workspace pde_linalg_cond1 needs for n x n (2*n*n pde_real and n ints);
 * 0 for n out of range. */
size_t pde_linalg_cond1_workspace_size(int n);

/* The 1-norm condition number ||A||_1 ||A^-1||_1, computed exactly through the
 * inverse (fine for small n). work: work_bytes >= pde_linalg_cond1_workspace_size(n),
 * PDE_ALIGN-aligned. *cond is set to +inf and PDE_ESINGULAR returned when A is
 * singular; PDE_EINVAL, PDE_ENOSPC, PDE_EDOM as above. */
int pde_linalg_cond1(int n, const pde_real *a, int lda, void *work, size_t work_bytes,
                     pde_real *cond);

/* Gauss-Legendre rule with n points (1 <= n <= PDE_LINALG_GL_MAX) on [lo, hi]:
 * x[i] ascending, w[i] > 0, sum w = hi - lo; exact for polynomials of degree 2n-1.
 * Nodes by Newton's method on the Legendre three-term recurrence from Tricomi's
 * initial guesses, computed in pde_real (nodes within a few eps in double, about
 * 1e-6 in float for n = 64). Returns 0, PDE_EINVAL (n out of range, NULL) or
 * PDE_EDOM (lo, hi not finite). */
int pde_linalg_gauss_legendre(int n, pde_real lo, pde_real hi, pde_real *x, pde_real *w);

/* Bytes of workspace pde_linalg_lstsq needs for an m x n problem with nrhs
 * right-hand sides; 0 for bad sizes. */
size_t pde_linalg_lstsq_workspace_size(int m, int n, int nrhs);

/* Least squares: X (n x nrhs, leading dimension ldx) minimising ||A X - B||_F, for
 * A m x n (m >= n, leading dimension lda) and B m x nrhs (ldb), by Householder QR
 * (not the normal equations: the condition number is not squared, which float
 * needs). A and B are not modified. rnorm, if not NULL, receives the residual
 * ||A X - B||_F.
 * Returns 0; PDE_EINVAL (sizes, m < n, NULL); PDE_ENOSPC (work_bytes too small);
 * PDE_EDOM (non-finite input); PDE_ESINGULAR when A is rank-deficient (a diagonal
 * entry of R below n * eps times the largest column norm). */
int pde_linalg_lstsq(int m, int n, const pde_real *a, int lda, const pde_real *b,
                     int nrhs, int ldb, pde_real *x, int ldx, pde_real *rnorm,
                     void *work, size_t work_bytes);

/* Eigen-decomposition of a symmetric 3x3 matrix (row-major a[9]) by cyclic Jacobi
 * rotations: eigenvalues ascending in w[3], unit eigenvectors in the columns of v[9]
 * (v[3 r + c] is row r of eigenvector c). For the planes of point sets (covariances). */
void pde_linalg_sym3_eig(const pde_real a[9], pde_real w[3], pde_real v[9]);

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_LINALG_H */
