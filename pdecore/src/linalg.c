/*
 * Small dense linear algebra (see pdecore/linalg.h): partial-pivoting LU, inverse,
 * exact 1-norm condition number, Householder least squares, Gauss-Legendre rules.
 */
#include "pdecore/linalg.h"
#include "pdecore/pdmath.h"

static bool sizes_ok(int n, int ld)
{
    return n >= 1 && n <= PDE_LINALG_MAX_N && ld >= n;
}

static bool all_finite(int m, int n, const pde_real *a, int lda)
{
    for (int i = 0; i < m; i++) {
        for (int j = 0; j < n; j++) {
            if (!pde_isfinite(a[i * lda + j])) {
                return false;
            }
        }
    }
    return true;
}

static void swap_rows(pde_real *a, int ld, int r1, int r2, int ncols)
{
    for (int j = 0; j < ncols; j++) {
        pde_real t = a[r1 * ld + j];
        a[r1 * ld + j] = a[r2 * ld + j];
        a[r2 * ld + j] = t;
    }
}

int pde_linalg_lu(int n, pde_real *a, int lda, int *piv)
{
    if (a == NULL || piv == NULL || !sizes_ok(n, lda)) {
        return PDE_EINVAL;
    }
    pde_real amax = PDE_R(0);
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            pde_real v = a[i * lda + j];
            if (!pde_isfinite(v)) {
                return PDE_EDOM;
            }
            amax = pde_fmax(amax, pde_fabs(v));
        }
    }
    const pde_real tiny = (pde_real)n * PDE_REAL_EPS * amax;
    for (int k = 0; k < n; k++) {
        int p = k;
        pde_real best = pde_fabs(a[k * lda + k]);
        for (int i = k + 1; i < n; i++) {
            pde_real v = pde_fabs(a[i * lda + k]);
            if (v > best) {
                best = v;
                p = i;
            }
        }
        piv[k] = p;
        if (!(best > tiny)) {
            return PDE_ESINGULAR;
        }
        if (p != k) {
            swap_rows(a, lda, k, p, n);
        }
        const pde_real d = a[k * lda + k];
        for (int i = k + 1; i < n; i++) {
            pde_real l = a[i * lda + k] / d;
            a[i * lda + k] = l;
            if (l != PDE_R(0)) {
                for (int j = k + 1; j < n; j++) {
                    a[i * lda + j] -= l * a[k * lda + j];
                }
            }
        }
    }
    return 0;
}

int pde_linalg_lu_solve(int n, const pde_real *lu, int lda, const int *piv,
                        pde_real *b, int nrhs, int ldb)
{
    if (lu == NULL || piv == NULL || b == NULL || !sizes_ok(n, lda) || nrhs < 1 ||
        nrhs > PDE_LINALG_MAX_N || ldb < nrhs) {
        return PDE_EINVAL;
    }
    for (int k = 0; k < n; k++) {
        int p = piv[k];
        if (p < k || p >= n) {
            return PDE_EINVAL;
        }
        if (p != k) {
            swap_rows(b, ldb, k, p, nrhs);
        }
    }
    for (int i = 1; i < n; i++) {
        for (int j = 0; j < i; j++) {
            pde_real l = lu[i * lda + j];
            if (l != PDE_R(0)) {
                for (int c = 0; c < nrhs; c++) {
                    b[i * ldb + c] -= l * b[j * ldb + c];
                }
            }
        }
    }
    for (int i = n - 1; i >= 0; i--) {
        for (int j = i + 1; j < n; j++) {
            pde_real u = lu[i * lda + j];
            if (u != PDE_R(0)) {
                for (int c = 0; c < nrhs; c++) {
                    b[i * ldb + c] -= u * b[j * ldb + c];
                }
            }
        }
        const pde_real d = lu[i * lda + i];
        for (int c = 0; c < nrhs; c++) {
            b[i * ldb + c] /= d;
        }
    }
    return 0;
}

size_t pde_linalg_inverse_workspace_size(int n)
{
    if (n < 1 || n > 46340) {
        return 0;
    }
    return pde_align_up((size_t)n * (size_t)n * sizeof(pde_real)) +
           pde_align_up((size_t)n * sizeof(int));
}

int pde_linalg_inverse(int n, const pde_real *a, int lda, pde_real *inv, int ldi,
                       void *work_, size_t work_bytes)
{
    if (a == NULL || inv == NULL || !sizes_ok(n, lda) || ldi < n) {
        return PDE_EINVAL;
    }
    if (work_ == NULL || work_bytes < pde_linalg_inverse_workspace_size(n)) {
        return PDE_ENOSPC;
    }
    pde_real *work = (pde_real *)work_;
    int *iwork = (int *)((unsigned char *)work_ +
                         pde_align_up((size_t)n * (size_t)n * sizeof(pde_real)));
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            work[i * n + j] = a[i * lda + j];
        }
    }
    int err = pde_linalg_lu(n, work, n, iwork);
    if (err) {
        return err;
    }
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            inv[i * ldi + j] = i == j ? PDE_R(1) : PDE_R(0);
        }
    }
    return pde_linalg_lu_solve(n, work, n, iwork, inv, n, ldi);
}

pde_real pde_linalg_norm1(int m, int n, const pde_real *a, int lda)
{
    if (a == NULL || m < 1 || n < 1 || lda < n) {
        return PDE_R(0);
    }
    pde_real best = PDE_R(0);
    for (int j = 0; j < n; j++) {
        pde_real s = PDE_R(0);
        for (int i = 0; i < m; i++) {
            s += pde_fabs(a[i * lda + j]);
        }
        best = pde_fmax(best, s);
    }
    return best;
}

size_t pde_linalg_cond1_workspace_size(int n)
{
    size_t w = pde_linalg_inverse_workspace_size(n);
    return w == 0 ? 0 : pde_align_up((size_t)n * (size_t)n * sizeof(pde_real)) + w;
}

int pde_linalg_cond1(int n, const pde_real *a, int lda, void *work, size_t work_bytes,
                     pde_real *cond)
{
    if (cond == NULL) {
        return PDE_EINVAL;
    }
    *cond = pde_inf();
    if (a == NULL || !sizes_ok(n, lda)) {
        return PDE_EINVAL;
    }
    if (work == NULL || work_bytes < pde_linalg_cond1_workspace_size(n)) {
        return PDE_ENOSPC;
    }
    const size_t inv_bytes = pde_align_up((size_t)n * (size_t)n * sizeof(pde_real));
    pde_real *inv = (pde_real *)work;
    int err = pde_linalg_inverse(n, a, lda, inv, n, (unsigned char *)work + inv_bytes,
                                 work_bytes - inv_bytes);
    if (err) {
        return err;
    }
    *cond = pde_linalg_norm1(n, n, a, lda) * pde_linalg_norm1(n, n, inv, n);
    return 0;
}

/* P_n(x) and P_n'(x) by the three-term recurrence. */
static void legendre(int n, pde_real x, pde_real *p, pde_real *dp)
{
    pde_real p0 = PDE_R(1), p1 = x;
    for (int k = 2; k <= n; k++) {
        pde_real pk = ((pde_real)(2 * k - 1) * x * p1 - (pde_real)(k - 1) * p0) / (pde_real)k;
        p0 = p1;
        p1 = pk;
    }
    *p = n == 0 ? PDE_R(1) : p1;
    /* (1 - x^2) P_n' = n (P_{n-1} - x P_n); nodes are interior, so 1 - x^2 > 0 */
    *dp = (pde_real)n * (p0 - x * p1) / (PDE_R(1) - x * x);
}

int pde_linalg_gauss_legendre(int n, pde_real lo, pde_real hi, pde_real *x, pde_real *w)
{
    if (x == NULL || w == NULL || n < 1 || n > PDE_LINALG_GL_MAX) {
        return PDE_EINVAL;
    }
    if (!pde_isfinite(lo) || !pde_isfinite(hi)) {
        return PDE_EDOM;
    }
    const pde_real half = PDE_R(0.5) * (hi - lo), mid = PDE_R(0.5) * (hi + lo);
    if (n == 1) {
        x[0] = mid;
        w[0] = hi - lo;
        return 0;
    }
    const int m = (n + 1) / 2;
    for (int i = 0; i < m; i++) {
        /* Tricomi's approximation of the i-th largest root */
        const pde_real nn = (pde_real)n;
        pde_real th = PDE_PI * ((pde_real)i + PDE_R(0.75)) / (nn + PDE_R(0.5));
        pde_real z = (PDE_R(1) - (nn - PDE_R(1)) / (PDE_R(8) * nn * nn * nn)) * pde_cos(th);
        pde_real p, dp;
        for (int it = 0; it < 100; it++) {
            legendre(n, z, &p, &dp);
            pde_real dz = p / dp;
            z -= dz;
            if (pde_fabs(dz) <= PDE_R(2) * PDE_REAL_EPS) {
                break;
            }
        }
        if (2 * i + 1 == n) {
            z = PDE_R(0);
        }
        legendre(n, z, &p, &dp);
        pde_real wi = PDE_R(2) / ((PDE_R(1) - z * z) * dp * dp);
        /* ascending order: the largest root goes last */
        x[n - 1 - i] = mid + half * z;
        x[i] = mid - half * z;
        w[n - 1 - i] = half * wi;
        w[i] = half * wi;
    }
    return 0;
}

/* y -= 2 v (v . y) / (v . v) over rows j..m-1; v and y are columns with strides. */
static void reflect(const pde_real *v, int vs, pde_real vtv, int j, int m, pde_real *y,
                    int ys)
{
    pde_real s = PDE_R(0);
    for (int i = j; i < m; i++) {
        s += v[(size_t)i * (size_t)vs] * y[(size_t)i * (size_t)ys];
    }
    s = PDE_R(2) * s / vtv;
    for (int i = j; i < m; i++) {
        y[(size_t)i * (size_t)ys] -= s * v[(size_t)i * (size_t)vs];
    }
}

size_t pde_linalg_lstsq_workspace_size(int m, int n, int nrhs)
{
    if (m < 1 || n < 1 || nrhs < 1 || m < n || m > 1000000 || n > PDE_LINALG_MAX_N ||
        nrhs > PDE_LINALG_MAX_N) {
        return 0;
    }
    size_t cells = (size_t)m * (size_t)n + (size_t)m * (size_t)nrhs + (size_t)n;
    return pde_align_up(cells * sizeof(pde_real));
}

int pde_linalg_lstsq(int m, int n, const pde_real *a, int lda, const pde_real *b,
                     int nrhs, int ldb, pde_real *x, int ldx, pde_real *rnorm,
                     void *work, size_t work_bytes)
{
    if (a == NULL || b == NULL || x == NULL || lda < n || ldb < nrhs || ldx < nrhs) {
        return PDE_EINVAL;
    }
    size_t need = pde_linalg_lstsq_workspace_size(m, n, nrhs);
    if (need == 0) {
        return PDE_EINVAL;
    }
    if (work == NULL || work_bytes < need) {
        return PDE_ENOSPC;
    }
    if (!all_finite(m, n, a, lda) || !all_finite(m, nrhs, b, ldb)) {
        return PDE_EDOM;
    }
    pde_real *q = (pde_real *)work;            /* m x n, overwritten by R and reflectors */
    pde_real *c = q + (size_t)m * (size_t)n;   /* m x nrhs, Q^T B */
    pde_real *diag = c + (size_t)m * (size_t)nrhs;
    pde_real colmax = PDE_R(0);
    for (int i = 0; i < m; i++) {
        for (int j = 0; j < n; j++) {
            q[(size_t)i * (size_t)n + (size_t)j] = a[(size_t)i * (size_t)lda + (size_t)j];
        }
        for (int j = 0; j < nrhs; j++) {
            c[(size_t)i * (size_t)nrhs + (size_t)j] = b[(size_t)i * (size_t)ldb + (size_t)j];
        }
    }
#define Q(i, j) q[(size_t)(i) * (size_t)n + (size_t)(j)]
#define C(i, j) c[(size_t)(i) * (size_t)nrhs + (size_t)(j)]
    for (int j = 0; j < n; j++) {
        /* column norm scaled against overflow in float */
        pde_real scale = PDE_R(0);
        for (int i = 0; i < m; i++) {
            scale = pde_fmax(scale, pde_fabs(Q(i, j)));
        }
        pde_real nrm = PDE_R(0);
        if (scale > PDE_R(0)) {
            pde_real s = PDE_R(0);
            for (int i = j; i < m; i++) {
                pde_real t = Q(i, j) / scale;
                s += t * t;
            }
            nrm = scale * pde_sqrt(s);
            pde_real full = PDE_R(0);
            for (int i = 0; i < m; i++) {
                pde_real t = Q(i, j) / scale;
                full += t * t;
            }
            colmax = pde_fmax(colmax, scale * pde_sqrt(full));
        }
        if (nrm == PDE_R(0)) {
            diag[j] = PDE_R(0);
            continue;
        }
        /* Householder vector v = x + sign(x0) |x| e0, stored in column j below and at j */
        pde_real alpha = Q(j, j) >= PDE_R(0) ? -nrm : nrm;
        Q(j, j) -= alpha;
        pde_real vtv = PDE_R(0);
        for (int i = j; i < m; i++) {
            vtv += Q(i, j) * Q(i, j);
        }
        for (int k = j + 1; k < n; k++) {
            reflect(q + j, n, vtv, j, m, q + k, n);
        }
        for (int k = 0; k < nrhs; k++) {
            reflect(q + j, n, vtv, j, m, c + k, nrhs);
        }
        diag[j] = alpha;
    }
    const pde_real tiny = (pde_real)n * PDE_REAL_EPS * colmax;
    for (int j = 0; j < n; j++) {
        if (!(pde_fabs(diag[j]) > tiny)) {
            return PDE_ESINGULAR;
        }
    }
    /* back substitution R X = (Q^T B)[0:n]; R's strict upper part is in Q above the
     * diagonal, its diagonal in diag */
    for (int k = 0; k < nrhs; k++) {
        for (int i = n - 1; i >= 0; i--) {
            pde_real s = C(i, k);
            for (int j = i + 1; j < n; j++) {
                s -= Q(i, j) * x[(size_t)j * (size_t)ldx + (size_t)k];
            }
            x[(size_t)i * (size_t)ldx + (size_t)k] = s / diag[i];
        }
    }
    if (rnorm != NULL) {
        pde_real s = PDE_R(0);
        for (int i = n; i < m; i++) {
            for (int k = 0; k < nrhs; k++) {
                s += C(i, k) * C(i, k);
            }
        }
        *rnorm = pde_sqrt(s);
    }
#undef Q
#undef C
    return 0;
}
