/* pdecore's small dense linear algebra: LU, inverse, condition number, Gauss-Legendre,
 * least squares, in the build's pde_real. */
#include "testkit.h"
#include "pdecore/linalg.h"

#if defined(PDE_REAL_FLOAT)
#define EPS 1.1920929e-07
#else
#define EPS 2.220446049250313e-16
#endif

static double lcg(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return (double)(*s >> 8) / 16777216.0;
}

static void test_lu_solves_random_systems_needing_pivots(void **state)
{
    uint32_t seed = 11;
    for (int n = 1; n <= 12; n++) {
        pde_real a[144], lu[144], b[12];
        int piv[12];
        for (int i = 0; i < n * n; i++) {
            a[i] = (pde_real)(2.0 * lcg(&seed) - 1.0);
        }
        if (n > 1) {
            a[0] = 0;   /* forces a row exchange at the first step */
        }
        /* b = A (1, 2, ..., n) */
        for (int i = 0; i < n; i++) {
            double s = 0;
            for (int j = 0; j < n; j++) {
                s += (double)a[i * n + j] * (double)(j + 1);
            }
            b[i] = (pde_real)s;
        }
        for (int i = 0; i < n * n; i++) {
            lu[i] = a[i];
        }
        assert_ok(pde_linalg_lu(n, lu, n, piv));
        assert_ok(pde_linalg_lu_solve(n, lu, n, piv, b, 1, 1));
        /* backward error: the residual of the computed solution */
        double rmax = 0, scale = 0;
        for (int i = 0; i < n; i++) {
            double s = 0, t = 0, want = 0;
            for (int j = 0; j < n; j++) {
                s += (double)a[i * n + j] * (double)b[j];
                t += fabs((double)a[i * n + j] * (double)b[j]);
                want += (double)a[i * n + j] * (double)(j + 1);
            }
            rmax = fmax(rmax, fabs(s - want));
            scale = fmax(scale, t);
        }
        if (!(rmax <= 64.0 * n * EPS * scale)) {
            fail_msg("n = %d: residual %.3g, expected <= %.3g", n, rmax, 64.0 * n * EPS * scale);
        }
    }
}

static void test_singular_matrix_is_reported(void **state)
{
    pde_real a[9] = {1, 2, 3, 2, 4, 6, 1, 0, 1};   /* row 2 = 2 * row 1 */
    int piv[3];
    assert_int_equal(pde_linalg_lu(3, a, 3, piv), PDE_ESINGULAR);
    pde_real z[4] = {0, 0, 0, 0}, inv[4], w[8];
    int iw[2];
    assert_int_equal(pde_linalg_inverse(2, z, 2, inv, 2, w, iw), PDE_ESINGULAR);
    pde_real c = 0;
    assert_int_equal(pde_linalg_cond1(2, z, 2, w, iw, &c), PDE_ESINGULAR);
    assert_true(c > 1e30);
    pde_real nanm[4] = {1, 0, 0, 0};
    nanm[3] = (pde_real)NAN;
    assert_int_equal(pde_linalg_lu(2, nanm, 2, piv), PDE_EDOM);
    assert_int_equal(pde_linalg_lu(0, a, 3, piv), PDE_EINVAL);
    assert_int_equal(pde_linalg_lu(3, a, 2, piv), PDE_EINVAL);
}

static void test_inverse_times_matrix_is_identity(void **state)
{
    uint32_t seed = 5;
    enum { n = 6 };
    pde_real a[n * n], inv[n * n], w[n * n];
    int iw[n];
    for (int i = 0; i < n * n; i++) {
        a[i] = (pde_real)(2.0 * lcg(&seed) - 1.0 + (i % (n + 1) == 0 ? 3.0 : 0.0));
    }
    assert_ok(pde_linalg_inverse(n, a, n, inv, n, w, iw));
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            double s = 0;
            for (int k = 0; k < n; k++) {
                s += (double)a[i * n + k] * (double)inv[k * n + j];
            }
            assert_near(s, i == j ? 1.0 : 0.0, 200 * EPS);
        }
    }
}

static void test_cond1_of_scaled_permutation_is_ratio_of_scales(void **state)
{
    /* A = P D: ||A||_1 = max d, ||A^-1||_1 = 1 / min d */
    pde_real a[16] = {0}, w[32];
    int iw[4];
    const double d[4] = {2.0, 0.5, 1e-3, 7.0};
    const int perm[4] = {2, 0, 3, 1};
    for (int i = 0; i < 4; i++) {
        a[perm[i] * 4 + i] = (pde_real)d[i];
    }
    pde_real c;
    assert_ok(pde_linalg_cond1(4, a, 4, w, iw, &c));
    assert_rel(c, 7.0 / 1e-3, 1e3 * EPS, 0);
    assert_near(pde_linalg_norm1(4, 4, a, 4), 7.0, 0);
}

static void test_gauss_legendre_integrates_degree_2n_minus_1_exactly(void **state)
{
    pde_real x[PDE_LINALG_GL_MAX], w[PDE_LINALG_GL_MAX];
    double worst = 0;
    for (int n = 1; n <= PDE_LINALG_GL_MAX; n++) {
        assert_ok(pde_linalg_gauss_legendre(n, 0, 1, x, w));
        double sw = 0;
        for (int i = 0; i < n; i++) {
            sw += (double)w[i];
            assert_true(w[i] > 0);
            if (i > 0) {
                assert_true(x[i] > x[i - 1]);
            }
            assert_true(x[i] > 0 && x[i] < 1);
        }
        assert_near(sw, 1.0, 64 * EPS);
        /* shifted Legendre-like test polynomial: (2x-1)^k integrates to 1/(k+1) for even k */
        for (int k = 0; k <= 2 * n - 1; k++) {
            double s = 0;
            for (int i = 0; i < n; i++) {
                s += (double)w[i] * pow(2.0 * (double)x[i] - 1.0, k);
            }
            double want = (k % 2) ? 0.0 : 1.0 / (k + 1);
            worst = fmax(worst, fabs(s - want));
        }
    }
    print_message("  Gauss-Legendre n <= 64 (%s): worst moment error %.3g\n", TEST_REAL_NAME, worst);
    assert_true(worst <= 200 * EPS);
    /* on [-1, 3]: weights sum to 4, symmetric about 1 */
    assert_ok(pde_linalg_gauss_legendre(7, -1, 3, x, w));
    assert_near(x[3], 1.0, 8 * EPS);
    assert_near(x[0] + x[6], 2.0, 16 * EPS);
    assert_int_equal(pde_linalg_gauss_legendre(0, 0, 1, x, w), PDE_EINVAL);
    assert_int_equal(pde_linalg_gauss_legendre(65, 0, 1, x, w), PDE_EINVAL);
    assert_int_equal(pde_linalg_gauss_legendre(3, 0, (pde_real)INFINITY, x, w), PDE_EDOM);
}

static void test_lstsq_recovers_polynomial_and_residual_is_orthogonal(void **state)
{
    enum { m = 40, n = 4, nrhs = 2 };
    pde_real a[m * n], b[m * nrhs], x[n * nrhs];
    static pde_real work[m * n + m * nrhs + n + 8];
    uint32_t seed = 9;
    const double c0[n] = {1.5, -2.0, 0.25, 3.0};
    for (int i = 0; i < m; i++) {
        double t = -1.0 + 2.0 * i / (m - 1);
        double p = 1;
        double y = 0;
        for (int j = 0; j < n; j++) {
            a[i * n + j] = (pde_real)p;
            y += c0[j] * p;
            p *= t;
        }
        b[i * nrhs] = (pde_real)y;                                 /* exact */
        b[i * nrhs + 1] = (pde_real)(y + 0.1 * (lcg(&seed) - 0.5)); /* noisy */
    }
    size_t need = pde_linalg_lstsq_workspace_size(m, n, nrhs);
    assert_true(need > 0 && need <= sizeof work);
    pde_real rn;
    assert_ok(pde_linalg_lstsq(m, n, a, n, b, nrhs, nrhs, x, nrhs, &rn, work, need));
    for (int j = 0; j < n; j++) {
        assert_near(x[j * nrhs], c0[j], 1e3 * EPS * 10);
    }
    /* normal equations hold for the noisy column: A^T (b - A x) = 0 */
    double r[m], rr = 0;
    for (int i = 0; i < m; i++) {
        double s = 0;
        for (int j = 0; j < n; j++) {
            s += (double)a[i * n + j] * (double)x[j * nrhs + 1];
        }
        r[i] = (double)b[i * nrhs + 1] - s;
        rr += r[i] * r[i];
    }
    for (int j = 0; j < n; j++) {
        double s = 0;
        for (int i = 0; i < m; i++) {
            s += (double)a[i * n + j] * r[i];
        }
        assert_near(s, 0.0, 1e3 * EPS);
    }
    assert_rel(rn, sqrt(rr), 1e-3, 1e-6);
    /* rank deficient: two equal columns */
    for (int i = 0; i < m; i++) {
        a[i * n + 3] = a[i * n + 1];
    }
    assert_int_equal(pde_linalg_lstsq(m, n, a, n, b, nrhs, nrhs, x, nrhs, NULL, work, need),
                     PDE_ESINGULAR);
    assert_int_equal(pde_linalg_lstsq(m, n, a, n, b, nrhs, nrhs, x, nrhs, NULL, work, need - 8),
                     PDE_ENOSPC);
    assert_int_equal(pde_linalg_lstsq(3, 4, a, n, b, nrhs, nrhs, x, nrhs, NULL, work, need),
                     PDE_EINVAL);
    b[5] = (pde_real)NAN;
    assert_int_equal(pde_linalg_lstsq(m, n, a, n, b, nrhs, nrhs, x, nrhs, NULL, work, need),
                     PDE_EDOM);
}

static void test_sym3_eig_diagonalises_a_rotated_diagonal(void **state)
{
    (void)state;
    /* A = R diag(1, 4, 9) R^T for a rotation R about (1, 2, 2) / 3 by 0.7 rad */
    double ax[3] = {1.0 / 3, 2.0 / 3, 2.0 / 3}, c = cos(0.7), s = sin(0.7), R[9], A[9];
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            double e = i == j ? 1.0 : 0.0;
            R[3 * i + j] = c * e + (1 - c) * ax[i] * ax[j];
        }
    }
    R[1] -= s * ax[2];
    R[2] += s * ax[1];
    R[3] += s * ax[2];
    R[5] -= s * ax[0];
    R[6] -= s * ax[1];
    R[7] += s * ax[0];
    const double d[3] = {9.0, 1.0, 4.0};
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            double t = 0;
            for (int k = 0; k < 3; k++) {
                t += R[3 * i + k] * d[k] * R[3 * j + k];
            }
            A[3 * i + j] = t;
        }
    }
    pde_real a[9], w[3], v[9];
    for (int i = 0; i < 9; i++) {
        a[i] = (pde_real)A[i];
    }
    pde_linalg_sym3_eig(a, w, v);
    assert_near(w[0], 1.0, 64 * EPS * 9);
    assert_near(w[1], 4.0, 64 * EPS * 9);
    assert_near(w[2], 9.0, 64 * EPS * 9);
    /* A v_c = w_c v_c, unit columns */
    for (int col = 0; col < 3; col++) {
        double nn = 0;
        for (int i = 0; i < 3; i++) {
            double av = 0;
            for (int k = 0; k < 3; k++) {
                av += A[3 * i + k] * (double)v[3 * k + col];
            }
            assert_near(av, (double)w[col] * (double)v[3 * i + col], 256 * EPS * 9);
            nn += (double)v[3 * i + col] * (double)v[3 * i + col];
        }
        assert_near(nn, 1.0, 64 * EPS);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_lu_solves_random_systems_needing_pivots),
        cmocka_unit_test(test_singular_matrix_is_reported),
        cmocka_unit_test(test_inverse_times_matrix_is_identity),
        cmocka_unit_test(test_cond1_of_scaled_permutation_is_ratio_of_scales),
        cmocka_unit_test(test_gauss_legendre_integrates_degree_2n_minus_1_exactly),
        cmocka_unit_test(test_lstsq_recovers_polynomial_and_residual_is_orthogonal),
        cmocka_unit_test(test_sym3_eig_diagonalises_a_rotated_diagonal),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
