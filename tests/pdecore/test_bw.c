/* Bloor-Wilson patches: boundary exactness, the PDE, accuracy against known solutions,
 * area/volume/centroid against 1D integrals, multi-patch C0, tessellation, bad input.
 * Test data are generated here (seeded random smooth curves, analytic shapes). */
#include "testkit.h"
#include "pdecore/bw.h"
#include "pdecore/linalg.h"
#include "pdecore/pdmath.h"

#if defined(PDE_REAL_FLOAT)
#define BOUNDARY_TOL 1e-4
#define EPS 1.1920929e-07
#else
#define BOUNDARY_TOL 1e-9
#define EPS 2.220446049250313e-16
#endif

#ifdef TESTKIT_MINI
#define BIG_M 256
#else
#define BIG_M 1024
#endif

static pde_real g_curves[4][3 * PDE_BW_MAX_M];
static pde_real g_rem[24 * PDE_BW_MAX_M / 2];
static pde_real g_work[2 * PDE_BW_MAX_M];

static double lcg(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return (double)(*s >> 8) / 16777216.0;
}

static double urand(uint32_t *s, double lo, double hi)
{
    return lo + (hi - lo) * lcg(s);
}

/* A random smooth closed curve sampled at M points: a centre plus modes 1..M/2 with
 * amplitudes falling like e^{-m/4} (so there is content above any N), or a point. */
static void random_curve(uint32_t *s, pde_real *xyz, int M, bool point, double size)
{
    double centre[3], A[3][64], B[3][64];
    const int top = M / 2 < 64 ? M / 2 : 64;
    for (int c = 0; c < 3; c++) {
        centre[c] = urand(s, -2, 2) * size;
        for (int m = 1; m <= top; m++) {
            double amp = size * exp(-(m - 1) / 4.0);
            A[c][m - 1] = urand(s, -1, 1) * amp;
            B[c][m - 1] = urand(s, -1, 1) * amp;
        }
    }
    for (int j = 0; j < M; j++) {
        double v = 2 * M_PI * j / M, x[3];
        /* cos mv, sin mv by the angle-addition recurrence (cheap where double is soft) */
        const double c1 = cos(v), s1 = sin(v);
        double cm = 1, sm = 0;
        for (int c = 0; c < 3; c++) {
            x[c] = centre[c];
        }
        for (int m = 1; m <= top && !point; m++) {
            const double cn = cm * c1 - sm * s1;
            sm = sm * c1 + cm * s1;
            cm = cn;
            for (int c = 0; c < 3; c++) {
                /* the Nyquist mode's sine is zero at the samples */
                x[c] += A[c][m - 1] * cm + (2 * m == M ? 0 : B[c][m - 1] * sm);
            }
        }
        for (int c = 0; c < 3; c++) {
            xyz[3 * j + c] = (pde_real)x[c];
        }
    }
}

static double max_abs(const pde_real *x, int n)
{
    double m = 0;
    for (int i = 0; i < n; i++) {
        m = fmax(m, fabs((double)x[i]));
    }
    return m;
}

static int solve4(const pde_bw_plan *plan, const int counts[4], unsigned flags,
                  pde_bw_patch *patch)
{
    pde_bw_curve cv[4];
    for (int k = 0; k < 4; k++) {
        cv[k].xyz = g_curves[k];
        cv[k].count = counts[k];
    }
    return pde_bw_solve(plan, cv, flags, g_rem, sizeof g_rem, g_work, sizeof g_work, patch);
}

/* ---- conditioning -------------------------------------------------------------------- */

/* the plain basis e^{anu}, u e^{anu}, e^{-anu}, u e^{-anu}, rows equilibrated, libm */
static double plain_cond(double al, double s, double t)
{
    const double us[4] = {0, s, t, 1};
    double m[4][4], inv[4][4];
    for (int k = 0; k < 4; k++) {
        double u = us[k], big = 0;
        double row[4] = {exp(al * u), u * exp(al * u), exp(-al * u), u * exp(-al * u)};
        for (int i = 0; i < 4; i++) {
            big = fmax(big, fabs(row[i]));
        }
        for (int i = 0; i < 4; i++) {
            m[k][i] = row[i] / big;
        }
    }
    /* Gauss-Jordan with partial pivoting, double */
    double a[4][8];
    for (int i = 0; i < 4; i++) {
        for (int j = 0; j < 4; j++) {
            a[i][j] = m[i][j];
            a[i][4 + j] = i == j;
        }
    }
    for (int c = 0; c < 4; c++) {
        int p = c;
        for (int i = c + 1; i < 4; i++) {
            if (fabs(a[i][c]) > fabs(a[p][c])) {
                p = i;
            }
        }
        for (int j = 0; j < 8; j++) {
            double tmp = a[c][j];
            a[c][j] = a[p][j];
            a[p][j] = tmp;
        }
        double d = a[c][c];
        for (int j = 0; j < 8; j++) {
            a[c][j] /= d;
        }
        for (int i = 0; i < 4; i++) {
            if (i != c) {
                double f = a[i][c];
                for (int j = 0; j < 8; j++) {
                    a[i][j] -= f * a[c][j];
                }
            }
        }
    }
    double n1 = 0, n2 = 0;
    for (int j = 0; j < 4; j++) {
        double s1 = 0, s2 = 0;
        for (int i = 0; i < 4; i++) {
            inv[i][j] = a[i][4 + j];
            s1 += fabs(m[i][j]);
            s2 += fabs(inv[i][j]);
        }
        n1 = fmax(n1, s1);
        n2 = fmax(n2, s2);
    }
    return n1 * n2;
}

static void test_condition_numbers_stay_small_across_a_n(void **state)
{
    const double an[5] = {0.1, 1, 5, 10, 30};
    const double st[2][2] = {{1.0 / 3, 2.0 / 3}, {0.2, 0.4}};
    for (int q = 0; q < 2; q++) {
        print_message("  cond1 (%s), s,t = %.3g,%.3g:", TEST_REAL_NAME, st[q][0], st[q][1]);
        for (int i = 0; i < 5; i++) {
            pde_real c;
            assert_ok(pde_bw_condition((pde_real)an[i], PDE_BW_POSITIONAL, (pde_real)st[q][0],
                                       (pde_real)st[q][1], &c));
            print_message("  a*n=%g: %.3g (plain e^anu %.3g)", an[i], (double)c,
                          plain_cond(an[i], st[q][0], st[q][1]));
            if (q == 0 && an[i] >= 5) {
                assert_true(c < 25);          /* docs/design.md: near 12 */
            }
            assert_true(c < 1e4);
            /* the small-a*n basis: far better than the degenerating exponentials */
            if (an[i] < 1) {
                assert_true(c * 100 < plain_cond(an[i], st[q][0], st[q][1]));
            }
        }
        print_message("\n");
    }
    print_message("  cond1 (%s), tangent set:", TEST_REAL_NAME);
    for (int i = 0; i < 5; i++) {
        pde_real c;
        assert_ok(pde_bw_condition((pde_real)an[i], PDE_BW_TANGENT, 0, 0, &c));
        print_message("  a*n=%g: %.3g", an[i], (double)c);
        assert_true(c < 1e3);
    }
    print_message("\n");
    pde_real c;
    assert_ok(pde_bw_condition(0, PDE_BW_POSITIONAL, PDE_R(0.3), PDE_R(0.7), &c));
    assert_true(c > 1 && c < 1e3);
}

/* ---- boundary exactness ---------------------------------------------------------------- */

static void check_boundary(int conditions, uint32_t seed)
{
    double worst = 0, worst_cond = 0;
    int solves = 0;
    for (int N = 1; N <= PDE_BW_MAX_N; N++) {
        const int Ms[4] = {2 * N + 1, 2 * N + 2, 4 * N + 3, N == PDE_BW_MAX_N ? BIG_M : 64};
        for (int mi = 0; mi < 4; mi++) {
            const int M = Ms[mi];
            const double a = urand(&seed, 0.3, 0.9);
            const double s = (N & 1) ? 0.3 : 1.0 / 3, t = (N & 1) ? 0.7 : 2.0 / 3;
            pde_bw_plan plan;
            assert_ok(pde_bw_plan_init(&plan, (pde_real)a, N, conditions, (pde_real)s,
                                       (pde_real)t));
            worst_cond = fmax(worst_cond, (double)plan.cond_max);
            int counts[4] = {M, M, M, M};
            /* a collapsed end in half the cases: the deepest point */
            const int end1 = conditions == PDE_BW_POSITIONAL ? 3 : 2;
            if (N & 1) {
                counts[end1] = 1;
            }
            for (int k = 0; k < 4; k++) {
                random_curve(&seed, g_curves[k], counts[k], counts[k] == 1, 1.0 + k);
            }
            pde_bw_patch p;
            assert_ok(solve4(&plan, counts, 0, &p));
            solves++;
            for (int k = 0; k < 4; k++) {
                double u;
                int deriv;
                if (conditions == PDE_BW_POSITIONAL) {
                    const double us[4] = {0, s, t, 1};
                    u = us[k];
                    deriv = 0;
                } else {
                    u = k < 2 ? 0 : 1;
                    deriv = k & 1;
                }
                const double scale = fmax(max_abs(g_curves[k], 3 * counts[k]), 1e-30);
                for (int j = 0; j < M; j++) {
                    pde_bw_point pt;
                    int err = pde_bw_eval_grid(&p, (pde_real)u, j, M, &pt);
                    assert_true(err == 0 || err == PDE_EDEGEN);
                    const pde_real *got = deriv ? pt.Xu : pt.X;
                    const pde_real *want = g_curves[k] + (counts[k] == 1 ? 0 : 3 * j);
                    for (int c = 0; c < 3; c++) {
                        double e = fabs((double)got[c] - (double)want[c]) / scale;
                        if (e > worst) {
                            worst = e;
                        }
                        if (!(e <= BOUNDARY_TOL)) {
                            fail_msg("N=%d M=%d curve %d sample %d coord %d: got %.9g, "
                                     "expected %.9g (relative error %.3g > %.1g)",
                                     N, M, k, j, c, (double)got[c], (double)want[c], e,
                                     BOUNDARY_TOL);
                        }
                    }
                }
            }
        }
    }
    print_message("  %s set (%s): %d solves, N = 1..16, worst boundary error %.3g relative,"
                  " worst cond %.3g\n",
                  conditions == PDE_BW_POSITIONAL ? "positional" : "tangent", TEST_REAL_NAME,
                  solves, worst, worst_cond);
}

static void test_positional_curves_reproduced_at_every_sample(void **state)
{
    check_boundary(PDE_BW_POSITIONAL, 101);
}

static void test_tangent_conditions_reproduced_at_every_sample(void **state)
{
    check_boundary(PDE_BW_TANGENT, 202);
}

/* ---- the PDE -------------------------------------------------------------------------- */

static void test_surface_without_remainder_satisfies_the_pde(void **state)
{
    uint32_t seed = 303;
    double worst = 0;
    for (int N = 1; N <= PDE_BW_MAX_N; N++) {
        for (int set = 0; set < 2; set++) {
            const int M = 4 * N + 5;
            const double a = urand(&seed, 2.0, 10.0) / N;   /* a*N in 2..10 */
            pde_bw_plan plan;
            assert_ok(pde_bw_plan_init(&plan, (pde_real)a, N, set, PDE_R(0.3), PDE_R(0.6)));
            int counts[4] = {M, M, M, M};
            for (int k = 0; k < 4; k++) {
                random_curve(&seed, g_curves[k], M, false, 1.0);
            }
            pde_bw_patch p;
            assert_ok(solve4(&plan, counts, PDE_BW_NO_REMAINDER, &p));
            assert_int_equal(p.rem_modes, 0);
            for (int q = 0; q < 12; q++) {
                const pde_real u = (pde_real)lcg(&seed), v = (pde_real)(2 * M_PI * lcg(&seed));
                pde_real d40[3], d22[3], d04[3];
                assert_ok(pde_bw_eval_deriv(&p, u, v, 4, 0, d40));
                assert_ok(pde_bw_eval_deriv(&p, u, v, 2, 2, d22));
                assert_ok(pde_bw_eval_deriv(&p, u, v, 0, 4, d04));
                const double a2 = a * a;
                for (int c = 0; c < 3; c++) {
                    double r = (double)d40[c] + 2 * a2 * (double)d22[c] + a2 * a2 * (double)d04[c];
                    double size = fabs((double)d40[c]) + 2 * a2 * fabs((double)d22[c]) +
                                  a2 * a2 * fabs((double)d04[c]);
                    double rel = size > 0 ? fabs(r) / size : 0;
                    worst = fmax(worst, rel);
                    if (!(rel <= 1e4 * EPS)) {
                        fail_msg("N=%d set %d at (%g, %g): PDE residual %.3g of terms %.3g "
                                 "(relative %.3g, expected <= %.3g)",
                                 N, set, (double)u, (double)v, r, size, rel, 1e4 * EPS);
                    }
                }
            }
        }
    }
    print_message("  (d_uu + a^2 d_vv)^2 X (%s): worst |residual| / sum|terms| = %.3g\n",
                  TEST_REAL_NAME, worst);
}

static void test_remainder_breaks_the_pde_but_only_above_mode_n(void **state)
{
    /* the same curves with and without remainder: the surfaces differ, and the
     * difference vanishes on the condition curves' Fourier truncation only */
    uint32_t seed = 404;
    const int N = 4, M = 32;
    pde_bw_plan plan;
    assert_ok(pde_bw_plan_init(&plan, PDE_R(0.8), N, PDE_BW_POSITIONAL, PDE_R(0.3), PDE_R(0.7)));
    int counts[4] = {M, M, M, M};
    for (int k = 0; k < 4; k++) {
        random_curve(&seed, g_curves[k], M, false, 1.0);
    }
    pde_bw_patch with, without;
    assert_ok(solve4(&plan, counts, 0, &with));
    assert_ok(solve4(&plan, counts, PDE_BW_NO_REMAINDER, &without));
    assert_int_equal(with.rem_modes, M / 2 - N);
    double diff = 0;
    for (int j = 0; j < M; j++) {
        pde_bw_point a, b;
        assert_ok(pde_bw_eval_grid(&with, PDE_R(0.5), j, M, &a));
        assert_ok(pde_bw_eval_grid(&without, PDE_R(0.5), j, M, &b));
        for (int c = 0; c < 3; c++) {
            diff = fmax(diff, fabs((double)a.X[c] - (double)b.X[c]));
        }
    }
    assert_true(diff > 1e-4);   /* the curves have content above N = 4 */
    /* modes <= N are identical */
    for (int n = 0; n <= N; n++) {
        assert_memory_equal(with.coef[n], without.coef[n], sizeof with.coef[n]);
    }
}

static void test_ring_and_quadrature_match_pointwise_evaluation(void **state)
{
    /* pde_bw_eval_ring and the area / volume quadrature evaluate the u-dependent part
     * once per u: they must give what pde_bw_eval_grid gives point by point, with and
     * without a remainder, in both bases (a n below and above 2) */
    uint32_t seed = 77;
    const int N = 4, M = 32;
    const double rates[2] = {0.3, 0.8};
    for (int r = 0; r < 2; r++) {
        pde_bw_plan plan;
        assert_ok(pde_bw_plan_init(&plan, (pde_real)rates[r], N, PDE_BW_POSITIONAL,
                                   PDE_R(0.3), PDE_R(0.7)));
        int counts[4] = {M, M, M, M};
        for (int k = 0; k < 4; k++) {
            random_curve(&seed, g_curves[k], M, false, 1.0);
        }
        for (int rem = 0; rem < 2; rem++) {
            pde_bw_patch p;
            assert_ok(solve4(&plan, counts, rem ? 0 : PDE_BW_NO_REMAINDER, &p));
            assert_int_equal(p.rem_modes, rem ? M / 2 - N : 0);
            const double tol = 64 * EPS * (double)p.scale;
            const int nv = 20;
            pde_real ring[4 * 20];
            for (int i = 0; i <= 10; i++) {
                const pde_real u = (pde_real)(i / 10.0);
                assert_ok(pde_bw_eval_ring(&p, u, nv, ring, 4));
                for (int j = 0; j < nv; j++) {
                    pde_bw_point pt;
                    int err = pde_bw_eval_grid(&p, u, j, nv, &pt);
                    assert_true(err == 0 || err == PDE_EDEGEN);
                    for (int c = 0; c < 3; c++) {
                        assert_near(ring[4 * j + c], pt.X[c], tol);
                    }
                }
            }
            /* the quadrature of pde_bw_area from pointwise evaluations */
            const int nq = 12, nvq = 40;
            pde_real gx[12], gw[12];
            assert_ok(pde_linalg_gauss_legendre(nq, 0, 1, gx, gw));
            double area = 0, vol = 0;
            const pde_real *ref = p.coef[0][0];
            for (int q = 0; q < nq; q++) {
                for (int j = 0; j < nvq; j++) {
                    pde_bw_point pt;
                    int err = pde_bw_eval_grid(&p, gx[q], j, nvq, &pt);
                    assert_true(err == 0 || err == PDE_EDEGEN);
                    const double n[3] = {
                        (double)pt.Xu[1] * pt.Xv[2] - (double)pt.Xu[2] * pt.Xv[1],
                        (double)pt.Xu[2] * pt.Xv[0] - (double)pt.Xu[0] * pt.Xv[2],
                        (double)pt.Xu[0] * pt.Xv[1] - (double)pt.Xu[1] * pt.Xv[0]};
                    const double w = (double)gw[q] * 2 * M_PI / nvq;
                    area += sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) * w;
                    for (int c = 0; c < 3; c++) {
                        vol += ((double)pt.X[c] - (double)ref[c]) * n[c] * w / 3;
                    }
                }
            }
            pde_real a_got;
            assert_ok(pde_bw_area(&p, nq, nvq, &a_got));
            const pde_bw_patch *set[1] = {&p};
            pde_bw_props pr;
            assert_ok(pde_bw_properties(set, NULL, 1, nq, nvq, &pr));
            const double scale2 = (double)p.scale * (double)p.scale;
            if (fabs((double)a_got - area) > 1e3 * EPS * scale2 ||
                fabs((double)pr.area - area) > 1e3 * EPS * scale2 ||
                fabs((double)pr.volume - vol) > 1e3 * EPS * scale2 * (double)p.scale) {
                fail_msg("a = %g, remainder %d: area %.9g / %.9g, volume %.9g, expected "
                         "area %.9g, volume %.9g", rates[r], rem, (double)a_got,
                         (double)pr.area, (double)pr.volume, area, vol);
            }
        }
    }
    pde_real xyz[3 * 4];
    pde_bw_patch bad;
    pde_memset(&bad, 0, sizeof bad);
    assert_int_equal(pde_bw_eval_ring(&bad, PDE_R(0.5), 4, xyz, 3), PDE_EINVAL);
}

/* ---- accuracy against a known solution ------------------------------------------------ */

/* X*(u, v) = sum_n sum_i phi_ni(u) (A cos nv + B sin nv), written here with libm in the
 * scaled exponential form e^{an(u-1)}, u e^{an(u-1)}, e^{-anu}, u e^{-anu} (a cubic in u
 * for n = 0), random coefficients: a true solution with modes <= N. */
typedef struct known {
    int N;
    double a, A[PDE_BW_MAX_N + 1][4][3], B[PDE_BW_MAX_N + 1][4][3];
} known;

static void known_eval(const known *k, double u, double v, double X[3], double Xu[3])
{
    for (int c = 0; c < 3; c++) {
        X[c] = Xu[c] = 0;
    }
    for (int n = 0; n <= k->N; n++) {
        double f[4], df[4];
        if (n == 0) {
            f[0] = 1; f[1] = u; f[2] = u * u; f[3] = u * u * u;
            df[0] = 0; df[1] = 1; df[2] = 2 * u; df[3] = 3 * u * u;
        } else {
            double al = k->a * n, e1 = exp(al * (u - 1)), e2 = exp(-al * u);
            f[0] = e1; f[1] = u * e1; f[2] = e2; f[3] = u * e2;
            df[0] = al * e1; df[1] = (1 + al * u) * e1; df[2] = -al * e2; df[3] = (1 - al * u) * e2;
        }
        double cn = cos(n * v), sn = sin(n * v);
        for (int i = 0; i < 4; i++) {
            for (int c = 0; c < 3; c++) {
                double m = k->A[n][i][c] * cn + k->B[n][i][c] * sn;
                X[c] += f[i] * m;
                Xu[c] += df[i] * m;
            }
        }
    }
}

static void known_errors(int conditions, int N, double a, uint32_t seed, double *ex,
                         double *exu)
{
    known k;
    k.N = N;
    k.a = a;
    for (int n = 0; n <= N; n++) {
        for (int i = 0; i < 4; i++) {
            for (int c = 0; c < 3; c++) {
                k.A[n][i][c] = urand(&seed, -1, 1) / (1 + n);
                k.B[n][i][c] = n ? urand(&seed, -1, 1) / (1 + n) : 0;
            }
        }
    }
    const double s = 1.0 / 3, t = 2.0 / 3;
    const int M = 2 * N + 1;
    for (int kk = 0; kk < 4; kk++) {
        for (int j = 0; j < M; j++) {
            double X[3], Xu[3];
            double u = conditions == PDE_BW_POSITIONAL ? (double[]){0, s, t, 1}[kk]
                                                       : (kk < 2 ? 0 : 1);
            known_eval(&k, u, 2 * M_PI * j / M, X, Xu);
            for (int c = 0; c < 3; c++) {
                g_curves[kk][3 * j + c] =
                    (pde_real)((conditions == PDE_BW_TANGENT && (kk & 1)) ? Xu[c] : X[c]);
            }
        }
    }
    pde_bw_plan plan;
    assert_ok(pde_bw_plan_init(&plan, (pde_real)a, N, conditions, (pde_real)s, (pde_real)t));
    pde_bw_patch p;
    int counts[4] = {M, M, M, M};
    assert_ok(solve4(&plan, counts, 0, &p));
    double emax = 0, eumax = 0, xmax = 0, xumax = 0;
    for (int iu = 0; iu <= 20; iu++) {
        for (int j = 0; j < 37; j++) {
            double u = iu / 20.0, v = 2 * M_PI * j / 37;
            double X[3], Xu[3];
            known_eval(&k, u, v, X, Xu);
            pde_bw_point pt;
            int err = pde_bw_eval(&p, (pde_real)u, (pde_real)v, &pt);
            assert_true(err == 0 || err == PDE_EDEGEN);
            for (int c = 0; c < 3; c++) {
                emax = fmax(emax, fabs((double)pt.X[c] - X[c]));
                eumax = fmax(eumax, fabs((double)pt.Xu[c] - Xu[c]));
                xmax = fmax(xmax, fabs(X[c]));
                xumax = fmax(xumax, fabs(Xu[c]));
            }
        }
    }
    *ex = emax / xmax;
    *exu = eumax / xumax;
}

static void test_known_solution_is_recovered_at_a_n_10(void **state)
{
    const struct { int set, N; double a; } cases[] = {
        {PDE_BW_POSITIONAL, 10, 1.0}, {PDE_BW_POSITIONAL, 16, 0.625},
        {PDE_BW_TANGENT, 10, 1.0}, {PDE_BW_TANGENT, 16, 0.625},
        {PDE_BW_POSITIONAL, 4, 0.25},
    };
    const double tol = PDE_REAL_IS_FLOAT ? 2e-5 : 1e-12;
    for (unsigned i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        double ex, exu;
        known_errors(cases[i].set, cases[i].N, cases[i].a, 500 + i, &ex, &exu);
        print_message("  %s N=%d a=%g (a*N=%g, %s): max |X - X*| / max|X*| = %.3g, "
                      "X_u: %.3g\n", cases[i].set ? "tangent" : "positional", cases[i].N,
                      cases[i].a, cases[i].a * cases[i].N, TEST_REAL_NAME, ex, exu);
        if (!(ex <= tol && exu <= 10 * tol)) {
            fail_msg("known solution: errors %.3g (X), %.3g (X_u), expected <= %.3g, %.3g",
                     ex, exu, tol, 10 * tol);
        }
    }
}

static void test_basis_switch_at_a_n_2_is_continuous(void **state)
{
    /* the cosh/sinh and the exponential bases span the same solutions: a patch solved
     * just below and just above a*n = 2 is the same surface */
    uint32_t seed = 606;
    const int N = 1, M = 8;
    int counts[4] = {M, M, M, M};
    for (int k = 0; k < 4; k++) {
        random_curve(&seed, g_curves[k], M, false, 1.0);
    }
    const double d = PDE_REAL_IS_FLOAT ? 1e-3 : 1e-7;
    pde_bw_plan lo, hi;
    assert_ok(pde_bw_plan_init(&lo, (pde_real)(2 - d), N, PDE_BW_POSITIONAL, PDE_R(0.3), PDE_R(0.7)));
    assert_ok(pde_bw_plan_init(&hi, (pde_real)(2 + d), N, PDE_BW_POSITIONAL, PDE_R(0.3), PDE_R(0.7)));
    pde_bw_patch a, b;
    assert_ok(solve4(&lo, counts, 0, &a));
    assert_ok(solve4(&hi, counts, 0, &b));
    double worst = 0;
    for (int i = 0; i <= 10; i++) {
        for (int j = 0; j < 16; j++) {
            pde_bw_point pa, pb;
            assert_ok(pde_bw_eval_grid(&a, (pde_real)(i / 10.0), j, 16, &pa));
            assert_ok(pde_bw_eval_grid(&b, (pde_real)(i / 10.0), j, 16, &pb));
            for (int c = 0; c < 3; c++) {
                worst = fmax(worst, fabs((double)pa.X[c] - (double)pb.X[c]));
            }
        }
    }
    if (!(worst <= 50 * d)) {
        fail_msg("surfaces at a = 2 -+ %g differ by %.3g, expected <= %.3g", d, worst, 50 * d);
    }
    /* each basis function satisfies its mode's ODE phi'''' - 2 al^2 phi'' + al^4 phi = 0 */
    for (int n = 0; n <= 6; n++) {
        const double a0 = 0.7, al = a0 * n;
        for (int q = 0; q <= 4; q++) {
            pde_real f0[4], f2[4], f4[4];
            pde_real u = (pde_real)(q / 4.0);
            assert_ok(pde_bw_basis((pde_real)a0, n, u, 0, f0));
            assert_ok(pde_bw_basis((pde_real)a0, n, u, 2, f2));
            assert_ok(pde_bw_basis((pde_real)a0, n, u, 4, f4));
            for (int i = 0; i < 4; i++) {
                double r = (double)f4[i] - 2 * al * al * (double)f2[i] + pow(al, 4) * (double)f0[i];
                double size = fabs((double)f4[i]) + 2 * al * al * fabs((double)f2[i]) +
                              pow(al, 4) * fabs((double)f0[i]) + 1e-300;
                assert_true(fabs(r) <= 1e3 * EPS * size || fabs(r) <= 1e-12);
            }
        }
    }
}

/* ---- properties: a closed surface of revolution ------------------------------------- */

/* A point at u = 0 and at u = 1, circles at s and t: modes 0 and 1 only. */
static void revolution_patch(pde_bw_patch *p, pde_bw_plan *plan)
{
    const int M = 8;
    assert_ok(pde_bw_plan_init(plan, PDE_R(1), 1, PDE_BW_POSITIONAL, PDE_R(1.0 / 3),
                               PDE_R(2.0 / 3)));
    const double r[4] = {0, 1.0, 0.8, 0}, z[4] = {0, 0.6, 1.4, 2.0};
    for (int k = 0; k < 4; k++) {
        for (int j = 0; j < M; j++) {
            double v = 2 * M_PI * j / M;
            g_curves[k][3 * j] = (pde_real)(r[k] * cos(v));
            g_curves[k][3 * j + 1] = (pde_real)(r[k] * sin(v));
            g_curves[k][3 * j + 2] = (pde_real)z[k];
        }
    }
    int counts[4] = {1, M, M, 1};
    assert_ok(solve4(plan, counts, 0, p));
    assert_true(p->flags & PDE_BW_COLLAPSED_U0);
    assert_true(p->flags & PDE_BW_COLLAPSED_U1);
}

static void test_revolution_area_volume_centroid_match_1d_integrals(void **state)
{
    pde_bw_plan plan;
    pde_bw_patch p;
    revolution_patch(&p, &plan);
    /* 1D integrals by composite Simpson over the profile A1(u) (radius), A0(u) (height) */
    const int n = 4000;
    double area = 0, vol = 0, zvol = 0, zarea = 0;
    for (int i = 0; i <= n; i++) {
        const double u = (double)i / n, w = (i == 0 || i == n) ? 1 : (i & 1) ? 4 : 2;
        pde_bw_point pt;
        int err = pde_bw_eval(&p, (pde_real)u, 0, &pt);
        assert_true(err == 0 || err == PDE_EDEGEN);
        const double A1 = pt.X[0], A0 = pt.X[2], dA1 = pt.Xu[0], dA0 = pt.Xu[2];
        assert_true(dA0 > 0);                  /* A0 monotone: the formula holds */
        assert_near(pt.X[1], 0, 1e3 * EPS);
        const double ds = fabs(A1) * sqrt(dA1 * dA1 + dA0 * dA0);
        area += w * 2 * M_PI * ds;
        vol += w * M_PI * A1 * A1 * fabs(dA0);
        zvol += w * M_PI * A1 * A1 * fabs(dA0) * A0;
        zarea += w * 2 * M_PI * ds * A0;
    }
    const double h3 = 1.0 / (3.0 * n);
    area *= h3;
    vol *= h3;
    zvol *= h3;
    zarea *= h3;
    /* X_u x X_v points inward on this surface (height grows with u): orientation -1 */
    const pde_bw_patch *set[1] = {&p};
    const int orient[1] = {-1};
    pde_bw_props pr;
    assert_ok(pde_bw_properties(set, orient, 1, 0, 0, &pr));
    pde_real a1;
    assert_ok(pde_bw_area(&p, 0, 0, &a1));
    const double tol = PDE_REAL_IS_FLOAT ? 1e-5 : 1e-8;
    print_message("  revolution (%s): area %.12g vs 1D %.12g (%.2g), volume %.12g vs %.12g "
                  "(%.2g), centroid z %.10g vs %.10g\n", TEST_REAL_NAME, (double)pr.area, area,
                  fabs(pr.area - area) / area, (double)pr.volume, vol,
                  fabs(pr.volume - vol) / vol, (double)pr.centroid[2], zvol / vol);
    assert_rel(pr.area, area, tol, 0);
    assert_rel(a1, area, tol, 0);
    assert_rel(pr.volume, vol, tol, 0);
    assert_rel(pr.centroid[2], zvol / vol, tol, 0);
    assert_rel(pr.area_centroid[2], zarea / area, tol, 0);
    assert_near(pr.centroid[0], 0, tol);
    assert_near(pr.centroid[1], 0, tol);
    assert_near(pr.closure, 0, tol);
    /* the wrong orientation gives the negative volume */
    const int wrong[1] = {1};
    assert_ok(pde_bw_properties(set, wrong, 1, 0, 0, &pr));
    assert_rel(pr.volume, -vol, tol, 0);
}

static void test_closed_mesh_is_welded_and_encloses_the_volume(void **state)
{
    pde_bw_plan plan;
    pde_bw_patch p;
    revolution_patch(&p, &plan);
    static pde_real xyz[3 * 4200], nrm[3 * 4200];
    static int32_t tri[3 * 8400];
    double prev_err = 1e30;
    const pde_bw_patch *set[1] = {&p};
    const int orient[1] = {-1};
    pde_bw_props pr;
    assert_ok(pde_bw_properties(set, orient, 1, 0, 0, &pr));
    for (int level = 0; level < 3; level++) {
        const int nu = 8 << level, nv = 16 << level;
        int nvert, ntri;
        assert_ok(pde_bw_mesh_size(&p, nu, nv, &nvert, &ntri));
        assert_int_equal(nvert, 2 + (nu - 2) * nv);        /* poles are one vertex each */
        assert_int_equal(ntri, 2 * nv + 2 * (nu - 3) * nv);
        assert_true(nvert <= 4200 && ntri <= 8400);
        assert_ok(pde_bw_tessellate(&p, nu, nv, xyz, nrm, nvert, tri, ntri, &nvert, &ntri));
        /* every directed edge appears once and its reverse once: closed, welded, oriented
         * (a quadratic check: the two coarser meshes) */
        for (int t = 0; t < (level < 2 ? ntri : 0); t++) {
            for (int e = 0; e < 3; e++) {
                int a = tri[3 * t + e], b = tri[3 * t + (e + 1) % 3];
                assert_true(a >= 0 && a < nvert && b >= 0 && b < nvert && a != b);
                int fwd = 0, rev = 0;
                for (int s = 0; s < ntri; s++) {
                    for (int f = 0; f < 3; f++) {
                        int c = tri[3 * s + f], d = tri[3 * s + (f + 1) % 3];
                        fwd += c == a && d == b;
                        rev += c == b && d == a;
                    }
                }
                if (fwd != 1 || rev != 1) {
                    fail_msg("edge %d-%d: %d times forward, %d reversed; expected 1 and 1",
                             a, b, fwd, rev);
                }
            }
        }
        /* poles are the given points */
        assert_near(xyz[2], 0.0, 0);
        assert_near(xyz[3 * (nvert - 1) + 2], 2.0, 0);
        /* signed volume of the triangle mesh -> the enclosed volume */
        double vol = 0;
        for (int t = 0; t < ntri; t++) {
            const pde_real *A = xyz + 3 * tri[3 * t], *B = xyz + 3 * tri[3 * t + 1],
                           *C = xyz + 3 * tri[3 * t + 2];
            vol += ((double)A[0] * ((double)B[1] * C[2] - (double)B[2] * C[1]) -
                    (double)A[1] * ((double)B[0] * C[2] - (double)B[2] * C[0]) +
                    (double)A[2] * ((double)B[0] * C[1] - (double)B[1] * C[0])) / 6;
        }
        double err = fabs(-vol - (double)pr.volume) / (double)pr.volume;
        print_message("  mesh %dx%d: volume error %.3g\n", nu, nv, err);
        assert_true(err < 0.7 * prev_err || err < 1e-4);
        prev_err = err;
        /* normals are unit, and at the poles along the axis (inward: -z at the bottom) */
        for (int v = 0; v < nvert; v++) {
            double l = sqrt((double)nrm[3 * v] * nrm[3 * v] + (double)nrm[3 * v + 1] * nrm[3 * v + 1] +
                            (double)nrm[3 * v + 2] * nrm[3 * v + 2]);
            assert_near(l, 1.0, 1e3 * EPS);
        }
        assert_near(nrm[2], 1.0, 1e-3);
        assert_near(nrm[3 * (nvert - 1) + 2], -1.0, 1e-3);
    }
}

/* ---- several patches -------------------------------------------------------------------- */

/* A wound-like interior of two patches (the paper's Fig. 6): margin c1, rings c2 c3,
 * common curve c4 at u = 1 of the first and u = 0 of the second, rings c5 c6, the
 * deepest point c7. */
static void two_patch_wound(pde_bw_patch *p1, pde_bw_patch *p2, pde_real *rem2, int M, int N)
{
    pde_bw_plan plan;
    assert_ok(pde_bw_plan_init(&plan, PDE_R(0.6), N, PDE_BW_POSITIONAL, PDE_R(1.0 / 3),
                               PDE_R(2.0 / 3)));
    /* rings: radius r(v) = R (1 + 0.15 cos 2v + 0.05 sin 3v), depth z */
    const double R[7] = {20, 17, 14, 11, 8, 4, 0}, Z[7] = {0, -1.5, -3, -4.2, -5.2, -5.8, -6};
    static pde_real ring[7][3 * 128];
    for (int c = 0; c < 7; c++) {
        for (int j = 0; j < M; j++) {
            double v = 2 * M_PI * j / M;
            double r = R[c] * (1 + 0.15 * cos(2 * v) + 0.05 * sin(3 * v));
            ring[c][3 * j] = (pde_real)(r * cos(v) + 3);
            ring[c][3 * j + 1] = (pde_real)(r * sin(v) - 2);
            ring[c][3 * j + 2] = (pde_real)(Z[c] + 0.3 * sin(v));
        }
    }
    pde_bw_curve a[4] = {{ring[0], M}, {ring[1], M}, {ring[2], M}, {ring[3], M}};
    pde_bw_curve b[4] = {{ring[3], M}, {ring[4], M}, {ring[5], M}, {ring[6], 1}};
    assert_ok(pde_bw_solve(&plan, a, 0, g_rem, sizeof g_rem, g_work, sizeof g_work, p1));
    assert_ok(pde_bw_solve(&plan, b, 0, rem2, 24 * sizeof(pde_real) * (size_t)(M / 2),
                           g_work, sizeof g_work, p2));
}

static void test_two_patches_meet_exactly_along_the_shared_curve(void **state)
{
    static pde_real rem2[24 * 64];
    pde_bw_patch p1, p2;
    const int M = 48;
    two_patch_wound(&p1, &p2, rem2, M, 8);
    uint32_t seed = 707;
    double worst = 0;
    for (int q = 0; q < 200; q++) {
        pde_real v = (pde_real)(urand(&seed, -1, 8));
        pde_bw_point a, b;
        assert_ok(pde_bw_eval(&p1, 1, v, &a));
        assert_ok(pde_bw_eval(&p2, 0, v, &b));
        for (int c = 0; c < 3; c++) {
            worst = fmax(worst, fabs((double)a.X[c] - (double)b.X[c]));
            /* the tangent along the curve agrees too (same curve, same parameter) */
            assert_near(a.Xv[c], b.Xv[c], 1e4 * EPS * p1.scale);
        }
    }
    const double tol = 200 * EPS * (double)p1.scale;
    print_message("  shared curve (%s): max gap %.3g (size %.3g)\n", TEST_REAL_NAME, worst,
                  (double)p1.scale);
    if (!(worst <= tol)) {
        fail_msg("patches part by %.3g along the shared curve, expected <= %.3g", worst, tol);
    }
}

static void test_coefficients_rebuild_the_same_patch(void **state)
{
    uint32_t seed = 808;
    const int N = 6, M = 13;
    pde_bw_plan plan;
    assert_ok(pde_bw_plan_init(&plan, PDE_R(0.9), N, PDE_BW_POSITIONAL, PDE_R(0.3), PDE_R(0.7)));
    int counts[4] = {M, M, M, 1};
    for (int k = 0; k < 4; k++) {
        random_curve(&seed, g_curves[k], counts[k], counts[k] == 1, 1.0);
    }
    pde_bw_patch p, q;
    assert_ok(solve4(&plan, counts, PDE_BW_NO_REMAINDER, &p));
    pde_real coef[(PDE_BW_MAX_N + 1) * 24];
    for (int n = 0; n <= N; n++) {
        for (int r = 0; r < 8; r++) {
            for (int c = 0; c < 3; c++) {
                coef[(n * 8 + r) * 3 + c] = p.coef[n][r][c];
            }
        }
    }
    assert_ok(pde_bw_patch_from_coef(&q, PDE_R(0.9), N, coef));
    assert_true(q.flags & PDE_BW_COLLAPSED_U1);
    assert_false(q.flags & PDE_BW_COLLAPSED_U0);
    for (int j = 0; j < 10; j++) {
        pde_bw_point a, b;
        pde_real u = (pde_real)(j / 9.0);
        assert_ok(pde_bw_eval_grid(&p, u, j, 10, &a));
        assert_ok(pde_bw_eval_grid(&q, u, j, 10, &b));
        assert_memory_equal(a.X, b.X, sizeof a.X);
        assert_memory_equal(a.Xvv, b.Xvv, sizeof a.Xvv);
    }
    /* mode 0 evaluated by hand from the documented layout: cubic in y = u - 1/2 */
    for (int c = 0; c < 3; c++) {
        pde_real phi[4];
        assert_ok(pde_bw_basis(PDE_R(0.9), 0, PDE_R(0.8), 0, phi));
        double y = 0.3;
        assert_near(phi[0], 1, 8 * EPS);
        assert_near(phi[1], y, 8 * EPS);
        assert_near(phi[2], y * y, 8 * EPS);
        assert_near(phi[3], y * y * y, 8 * EPS);
    }
    /* mode 3 at a = 0.9 (a*n = 2.7): the scaled exponentials */
    pde_real phi[4];
    assert_ok(pde_bw_basis(PDE_R(0.9), 3, PDE_R(0.25), 0, phi));
    assert_rel(phi[0], exp(2.7 * (0.25 - 1)), 16 * EPS, 0);
    assert_rel(phi[1], 0.25 * exp(2.7 * (0.25 - 1)), 16 * EPS, 0);
    assert_rel(phi[2], exp(-2.7 * 0.25), 16 * EPS, 0);
    assert_rel(phi[3], 0.25 * exp(-2.7 * 0.25), 16 * EPS, 0);
}

/* pde_bw_basis_derivs gives, in one call, what pde_bw_basis gives one derivative at a
 * time, on both sides of the basis switch (a*n = 2), and rejects what it rejects */
static void test_basis_derivs_match_basis_one_derivative_at_a_time(void **state)
{
    (void)state;
    const double as[3] = {0.25, 0.5, 1.0};
    for (int ia = 0; ia < 3; ia++) {
        for (int n = 0; n <= PDE_BW_MAX_N + 1; n += 3) {
            for (int k = 0; k <= 8; k++) {
                const pde_real u = (pde_real)(k / 8.0);
                pde_real all[5][4], one[4];
                assert_ok(pde_bw_basis_derivs((pde_real)as[ia], n, u, 4, all));
                for (int d = 0; d <= 4; d++) {
                    assert_ok(pde_bw_basis((pde_real)as[ia], n, u, d, one));
                    for (int i = 0; i < 4; i++) {
                        assert_true(all[d][i] == one[i]);
                    }
                }
            }
        }
    }
    pde_real t[5][4];
    assert_int_equal(pde_bw_basis_derivs(1, 0, 0, 5, t), PDE_EINVAL);
    assert_int_equal(pde_bw_basis_derivs(1, -1, 0, 1, t), PDE_EINVAL);
    assert_int_equal(pde_bw_basis_derivs(0, 1, 0, 1, t), PDE_EINVAL);
    assert_int_equal(pde_bw_basis_derivs(1, 1, (pde_real)NAN, 1, t), PDE_EDOM);
    assert_int_equal(pde_bw_basis_derivs(1, 1, 0, 1, NULL), PDE_EINVAL);
}

static void test_cardinal_functions_interpolate_and_rebuild_modes(void **state)
{
    for (int set = 0; set < 2; set++) {
        pde_bw_plan plan;
        assert_ok(pde_bw_plan_init(&plan, PDE_R(0.8), 6, set, PDE_R(0.25), PDE_R(0.6)));
        const double us[4] = {0, 0.25, 0.6, 1};
        for (int n = 0; n <= 7; n++) {
            for (int j = 0; j < 4; j++) {
                pde_real g[4];
                const double u = set == PDE_BW_POSITIONAL ? us[j] : (j < 2 ? 0 : 1);
                const int d = set == PDE_BW_POSITIONAL ? 0 : (j & 1);
                assert_ok(pde_bw_cardinal(&plan, n, (pde_real)u, d, g));
                for (int k = 0; k < 4; k++) {
                    assert_near(g[k], j == k ? 1.0 : 0.0, 1e3 * EPS);
                }
            }
        }
        /* a solved patch's mode 3 at u = 0.45 is the cardinal combination of the
         * curves' DFT coefficients */
        uint32_t seed = 77 + (uint32_t)set;
        const int M = 15;
        int counts[4] = {M, M, M, M};
        for (int k = 0; k < 4; k++) {
            random_curve(&seed, g_curves[k], M, false, 1.0);
        }
        pde_bw_patch p;
        assert_ok(solve4(&plan, counts, PDE_BW_NO_REMAINDER, &p));
        pde_real g[4], phi[4];
        assert_ok(pde_bw_cardinal(&plan, 3, PDE_R(0.45), 1, g));
        assert_ok(pde_bw_basis(PDE_R(0.8), 3, PDE_R(0.45), 1, phi));
        for (int c = 0; c < 3; c++) {
            double viacoef = 0, viacard = 0;
            for (int i = 0; i < 4; i++) {
                viacoef += (double)phi[i] * (double)p.coef[3][i][c];
            }
            for (int k = 0; k < 4; k++) {
                double cm = 0;
                for (int j = 0; j < M; j++) {
                    cm += 2.0 / M * (double)g_curves[k][3 * j + c] * cos(3 * 2 * M_PI * j / M);
                }
                viacard += (double)g[k] * cm;
            }
            assert_near(viacard, viacoef, 1e3 * EPS);
        }
        assert_int_equal(pde_bw_cardinal(&plan, 8, 0, 0, g), PDE_EINVAL);
        assert_int_equal(pde_bw_cardinal(&plan, 1, PDE_R(1.1), 0, g), PDE_EINVAL);
    }
}

static void test_plan_is_reusable_and_unchanged_by_solves(void **state)
{
    uint32_t seed = 909;
    pde_bw_plan plan, copy;
    assert_ok(pde_bw_plan_init(&plan, PDE_R(0.7), 5, PDE_BW_POSITIONAL, PDE_R(0.3), PDE_R(0.6)));
    copy = plan;
    int counts[4] = {20, 20, 20, 20};
    pde_bw_patch p;
    for (int r = 0; r < 3; r++) {
        for (int k = 0; k < 4; k++) {
            random_curve(&seed, g_curves[k], 20, false, 1.0);
        }
        assert_ok(solve4(&plan, counts, 0, &p));
    }
    assert_memory_equal(&plan, &copy, sizeof plan);
    assert_true(plan.cond_max >= plan.cond[0] && plan.cond[6] > 0 && plan.cond[7] == 0);
}

static void test_normals_are_unit_and_orthogonal_to_tangents(void **state)
{
    uint32_t seed = 1001;
    static pde_real rem2[24 * 64];
    pde_bw_patch p1, p2;
    two_patch_wound(&p1, &p2, rem2, 32, 6);
    for (int q = 0; q < 100; q++) {
        pde_bw_point pt;
        const pde_bw_patch *p = (q & 1) ? &p2 : &p1;
        assert_ok(pde_bw_eval(p, (pde_real)urand(&seed, 0, 1), (pde_real)urand(&seed, 0, 7), &pt));
        double l = 0, du = 0, dv = 0;
        for (int c = 0; c < 3; c++) {
            l += (double)pt.normal[c] * pt.normal[c];
            du += (double)pt.normal[c] * pt.Xu[c];
            dv += (double)pt.normal[c] * pt.Xv[c];
        }
        assert_near(l, 1, 1e2 * EPS);
        assert_near(du, 0, 1e3 * EPS * p->scale);
        assert_near(dv, 0, 1e3 * EPS * p->scale);
    }
    /* at the deepest point (collapsed) the normal is the limit from inside */
    pde_bw_point at, near;
    assert_ok(pde_bw_eval(&p2, 1, PDE_R(0.4), &at));
    assert_ok(pde_bw_eval(&p2, PDE_R(0.999), PDE_R(0.4), &near));
    double dot = 0;
    for (int c = 0; c < 3; c++) {
        dot += (double)at.normal[c] * near.normal[c];
    }
    assert_true(dot > 0.99);
}

static void test_mesh_area_converges_to_patch_area(void **state)
{
    static pde_real rem2[24 * 64];
    pde_bw_patch p1, p2;
    two_patch_wound(&p1, &p2, rem2, 32, 6);
    pde_real area;
    assert_ok(pde_bw_area(&p2, 0, 0, &area));
    static pde_real xyz[3 * 4200];
    static int32_t tri[3 * 8400];
    double prev = 1e30;
    for (int level = 0; level < 3; level++) {
        const int nu = 8 << level, nv = 16 << level;
        int nvert, ntri;
        assert_ok(pde_bw_tessellate(&p2, nu, nv, xyz, NULL, 4200, tri, 8400, &nvert, &ntri));
        assert_int_equal(nvert, 1 + (nu - 1) * nv);
        double ma = 0;
        for (int t = 0; t < ntri; t++) {
            const pde_real *A = xyz + 3 * tri[3 * t], *B = xyz + 3 * tri[3 * t + 1],
                           *C = xyz + 3 * tri[3 * t + 2];
            double e1[3], e2[3];
            for (int c = 0; c < 3; c++) {
                e1[c] = (double)B[c] - A[c];
                e2[c] = (double)C[c] - A[c];
            }
            double x = e1[1] * e2[2] - e1[2] * e2[1], y = e1[2] * e2[0] - e1[0] * e2[2],
                   z = e1[0] * e2[1] - e1[1] * e2[0];
            ma += 0.5 * sqrt(x * x + y * y + z * z);
        }
        double err = fabs(ma - (double)area) / (double)area;
        print_message("  bed patch mesh %dx%d: area %.6g vs %.6g (error %.3g)\n", nu, nv, ma,
                      (double)area, err);
        assert_true(err < 0.5 * prev);   /* second order: about a quarter per halving */
        prev = err;
    }
    /* the closed set bed + lid: closure and a positive volume */
}

/* ---- bad input -------------------------------------------------------------------------- */

static void test_bad_inputs_get_their_codes(void **state)
{
    pde_bw_plan plan;
    assert_int_equal(pde_bw_plan_init(&plan, 1, 0, PDE_BW_POSITIONAL, PDE_R(0.3), PDE_R(0.6)), PDE_EINVAL);
    assert_int_equal(pde_bw_plan_init(&plan, 1, 17, PDE_BW_POSITIONAL, PDE_R(0.3), PDE_R(0.6)), PDE_EINVAL);
    assert_int_equal(pde_bw_plan_init(&plan, 1, 4, PDE_BW_POSITIONAL, PDE_R(0.6), PDE_R(0.6)), PDE_EINVAL);
    assert_int_equal(pde_bw_plan_init(&plan, 1, 4, PDE_BW_POSITIONAL, PDE_R(0.7), PDE_R(0.6)), PDE_EINVAL);
    assert_int_equal(pde_bw_plan_init(&plan, 1, 4, PDE_BW_POSITIONAL, 0, PDE_R(0.6)), PDE_EINVAL);
    assert_int_equal(pde_bw_plan_init(&plan, 1, 4, PDE_BW_POSITIONAL, PDE_R(0.3), 1), PDE_EINVAL);
    assert_int_equal(pde_bw_plan_init(&plan, 0, 4, PDE_BW_POSITIONAL, PDE_R(0.3), PDE_R(0.6)), PDE_EINVAL);
    assert_int_equal(pde_bw_plan_init(&plan, -1, 4, PDE_BW_TANGENT, 0, 0), PDE_EINVAL);
    assert_int_equal(pde_bw_plan_init(&plan, (pde_real)NAN, 4, PDE_BW_TANGENT, 0, 0), PDE_EDOM);
    assert_int_equal(pde_bw_plan_init(&plan, 1, 4, PDE_BW_POSITIONAL, (pde_real)NAN, PDE_R(0.6)), PDE_EDOM);
    assert_int_equal(pde_bw_plan_init(&plan, 1, 4, 7, PDE_R(0.3), PDE_R(0.6)), PDE_EINVAL);
    assert_int_equal(pde_bw_plan_init(NULL, 1, 4, PDE_BW_TANGENT, 0, 0), PDE_EINVAL);
    /* a condition number beyond what the precision can carry: s and t a few ulps apart */
    const double gap = PDE_REAL_IS_FLOAT ? ldexp(1, -20) : ldexp(1, -50);
    assert_int_equal(pde_bw_plan_init(&plan, 1, 4, PDE_BW_POSITIONAL, PDE_R(0.5),
                                      (pde_real)(0.5 + gap)), PDE_ESINGULAR);
    assert_int_equal(pde_bw_plan_init(&plan, 60, 16, PDE_BW_POSITIONAL, PDE_R(0.3), PDE_R(0.6)),
                     PDE_EINVAL);   /* a (N + 1) > 1000 */

    uint32_t seed = 1234;
    const int N = 4, M = 16;
    assert_ok(pde_bw_plan_init(&plan, 1, N, PDE_BW_POSITIONAL, PDE_R(0.3), PDE_R(0.6)));
    for (int k = 0; k < 4; k++) {
        random_curve(&seed, g_curves[k], M, false, 1.0);
    }
    pde_bw_curve cv[4] = {{g_curves[0], M}, {g_curves[1], M}, {g_curves[2], M}, {g_curves[3], M}};
    pde_bw_patch p;
    p.N = 99;
    const size_t rb = pde_bw_remainder_size(M, N), wb = pde_bw_solve_workspace_size(M);
    assert_int_equal(rb, 24 * (M / 2 - N) * sizeof(pde_real));
    assert_ok(pde_bw_solve(&plan, cv, 0, g_rem, rb, g_work, wb, &p));
    /* workspace or remainder storage one real short */
    assert_int_equal(pde_bw_solve(&plan, cv, 0, g_rem, rb, g_work, wb - sizeof(pde_real), &p), PDE_ENOSPC);
    assert_int_equal(pde_bw_solve(&plan, cv, 0, g_rem, rb - sizeof(pde_real), g_work, wb, &p), PDE_ENOSPC);
    assert_int_equal(pde_bw_solve(&plan, cv, 0, NULL, 0, g_work, wb, &p), PDE_ENOSPC);
    /* without remainder no storage is needed */
    assert_ok(pde_bw_solve(&plan, cv, PDE_BW_NO_REMAINDER, NULL, 0, g_work, wb, &p));
    /* NaN and Inf samples */
    pde_real keep = g_curves[2][7];
    g_curves[2][7] = (pde_real)NAN;
    assert_int_equal(pde_bw_solve(&plan, cv, 0, g_rem, rb, g_work, wb, &p), PDE_EDOM);
    g_curves[2][7] = (pde_real)INFINITY;
    assert_int_equal(pde_bw_solve(&plan, cv, 0, g_rem, rb, g_work, wb, &p), PDE_EDOM);
    g_curves[2][7] = keep;
    /* too few samples for N modes: 2N samples */
    pde_bw_curve few[4] = {{g_curves[0], 2 * N}, {g_curves[1], 2 * N}, {g_curves[2], 2 * N},
                           {g_curves[3], 2 * N}};
    assert_int_equal(pde_bw_solve(&plan, few, 0, g_rem, rb, g_work, wb, &p), PDE_EINVAL);
    /* mixed counts */
    pde_bw_curve mixed[4] = {{g_curves[0], M}, {g_curves[1], M - 1}, {g_curves[2], M}, {g_curves[3], M}};
    assert_int_equal(pde_bw_solve(&plan, mixed, 0, g_rem, rb, g_work, wb, &p), PDE_EINVAL);
    /* too many samples */
    pde_bw_curve many[4] = {{g_curves[0], PDE_BW_MAX_M + 1}, {g_curves[1], 1}, {g_curves[2], 1},
                            {g_curves[3], 1}};
    assert_int_equal(pde_bw_solve(&plan, many, 0, g_rem, rb, g_work, wb, &p), PDE_EINVAL);
    assert_int_equal(pde_bw_solve(&plan, cv, 8u, g_rem, rb, g_work, wb, &p), PDE_EINVAL);
    assert_int_equal(pde_bw_solve(NULL, cv, 0, g_rem, rb, g_work, wb, &p), PDE_EINVAL);
    /* degenerate patches: everything at one point; everything on a line */
    for (int k = 0; k < 4; k++) {
        for (int j = 0; j < M; j++) {
            for (int c = 0; c < 3; c++) {
                g_curves[k][3 * j + c] = (pde_real)(c == 0 ? 1.5 : -2);
            }
        }
    }
    assert_int_equal(pde_bw_solve(&plan, cv, 0, g_rem, rb, g_work, wb, &p), PDE_EDEGEN);
    assert_int_equal(p.N, 0);    /* cleared, so it cannot be evaluated */
    pde_bw_point pt;
    assert_int_equal(pde_bw_eval(&p, PDE_R(0.5), 0, &pt), PDE_EINVAL);
    for (int k = 0; k < 4; k++) {
        for (int j = 0; j < M; j++) {
            double x = cos(2 * M_PI * j / M) * (1 + k);
            g_curves[k][3 * j] = (pde_real)x;
            g_curves[k][3 * j + 1] = (pde_real)(2 * x);
            g_curves[k][3 * j + 2] = (pde_real)(-x);
        }
    }
    assert_int_equal(pde_bw_solve(&plan, cv, 0, g_rem, rb, g_work, wb, &p), PDE_EDEGEN);
    pde_bw_curve points[4] = {{g_curves[0], 1}, {g_curves[1], 1}, {g_curves[2], 1}, {g_curves[3], 1}};
    assert_int_equal(pde_bw_solve(&plan, points, 0, g_rem, rb, g_work, wb, &p), PDE_EDEGEN);

    /* evaluation and tessellation */
    for (int k = 0; k < 4; k++) {
        random_curve(&seed, g_curves[k], M, false, 1.0);
    }
    assert_ok(pde_bw_solve(&plan, cv, 0, g_rem, rb, g_work, wb, &p));
    assert_int_equal(pde_bw_eval(&p, PDE_R(1.5), 0, &pt), PDE_EINVAL);
    assert_int_equal(pde_bw_eval(&p, PDE_R(-0.01), 0, &pt), PDE_EINVAL);
    assert_int_equal(pde_bw_eval(&p, (pde_real)NAN, 0, &pt), PDE_EDOM);
    assert_int_equal(pde_bw_eval(&p, 0, (pde_real)INFINITY, &pt), PDE_EDOM);
    assert_int_equal(pde_bw_eval_grid(&p, 0, 1, 0, &pt), PDE_EINVAL);
    pde_real d[4];
    assert_int_equal(pde_bw_eval_deriv(&p, 0, 0, 5, 0, d), PDE_EINVAL);
    static pde_real xyz[3 * 100];
    static int32_t tri[3 * 200];
    int nvert, ntri;
    assert_int_equal(pde_bw_mesh_size(&p, 1, 8, &nvert, &ntri), PDE_EINVAL);
    assert_int_equal(pde_bw_mesh_size(&p, 4, 2, &nvert, &ntri), PDE_EINVAL);
    assert_ok(pde_bw_mesh_size(&p, 5, 10, &nvert, &ntri));
    assert_int_equal(pde_bw_tessellate(&p, 5, 10, xyz, NULL, nvert - 1, tri, ntri, &nvert, &ntri),
                     PDE_ENOSPC);
    assert_ok(pde_bw_mesh_size(&p, 5, 10, &nvert, &ntri));
    assert_int_equal(pde_bw_tessellate(&p, 5, 10, xyz, NULL, nvert, tri, ntri - 1, &nvert, &ntri),
                     PDE_ENOSPC);
    pde_real area;
    assert_int_equal(pde_bw_area(&p, 65, 0, &area), PDE_EINVAL);
    const pde_bw_patch *set[1] = {&p};
    const int bad[1] = {2};
    pde_bw_props pr;
    assert_int_equal(pde_bw_properties(set, bad, 1, 0, 0, &pr), PDE_EINVAL);
    assert_int_equal(pde_bw_properties(set, NULL, 0, 0, 0, &pr), PDE_EINVAL);
    /* coefficient input */
    pde_real coef[24 * 5] = {0};
    assert_int_equal(pde_bw_patch_from_coef(&p, 1, 4, coef), PDE_EDEGEN);
    coef[3 * 1] = 1;         /* a_02: X = (y, 0, 0) only: a line */
    assert_int_equal(pde_bw_patch_from_coef(&p, 1, 4, coef), PDE_EDEGEN);
    coef[5] = (pde_real)NAN;
    assert_int_equal(pde_bw_patch_from_coef(&p, 1, 4, coef), PDE_EDOM);
    assert_int_equal(pde_bw_patch_from_coef(&p, 1, 0, coef), PDE_EINVAL);
    assert_int_equal(pde_bw_basis(1, 18, 0, 0, d), PDE_EINVAL);
    assert_int_equal(pde_bw_basis(1, 1, 0, 5, d), PDE_EINVAL);
    pde_real c;
    assert_int_equal(pde_bw_condition(-1, PDE_BW_POSITIONAL, PDE_R(0.3), PDE_R(0.6), &c), PDE_EINVAL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_condition_numbers_stay_small_across_a_n),
        cmocka_unit_test(test_positional_curves_reproduced_at_every_sample),
        cmocka_unit_test(test_tangent_conditions_reproduced_at_every_sample),
        cmocka_unit_test(test_surface_without_remainder_satisfies_the_pde),
        cmocka_unit_test(test_remainder_breaks_the_pde_but_only_above_mode_n),
        cmocka_unit_test(test_ring_and_quadrature_match_pointwise_evaluation),
        cmocka_unit_test(test_known_solution_is_recovered_at_a_n_10),
        cmocka_unit_test(test_basis_switch_at_a_n_2_is_continuous),
        cmocka_unit_test(test_revolution_area_volume_centroid_match_1d_integrals),
        cmocka_unit_test(test_closed_mesh_is_welded_and_encloses_the_volume),
        cmocka_unit_test(test_two_patches_meet_exactly_along_the_shared_curve),
        cmocka_unit_test(test_coefficients_rebuild_the_same_patch),
        cmocka_unit_test(test_basis_derivs_match_basis_one_derivative_at_a_time),
        cmocka_unit_test(test_cardinal_functions_interpolate_and_rebuild_modes),
        cmocka_unit_test(test_plan_is_reusable_and_unchanged_by_solves),
        cmocka_unit_test(test_normals_are_unit_and_orthogonal_to_tangents),
        cmocka_unit_test(test_mesh_area_converges_to_patch_area),
        cmocka_unit_test(test_bad_inputs_get_their_codes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
