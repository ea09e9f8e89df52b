/* The solid mapping: the 3D biharmonic solver against manufactured solutions, its
 * multigrid rate, the mass quadrature against an exact solid, and the mass of a closed
 * wound-like two-patch shape against its surface-integral volume. */
#include "testkit.h"
#include "pdecore/bw.h"

#if defined(PDE_REAL_FLOAT)
#define EPS 1.1920929e-07
#else
#define EPS 2.220446049250313e-16
#endif

#ifdef TESTKIT_MINI
#define NU_MAX 16
#else
#define NU_MAX 32
#endif
#define NODES_MAX ((NU_MAX + 1) * (4 * NU_MAX) * (NU_MAX + 1))

static pde_real g_x[NODES_MAX], g_lap[NODES_MAX];
static pde_real g_xyz[3 * NODES_MAX];
static double g_work[(4 * NODES_MAX * sizeof(pde_real)) / sizeof(double) + 8];

static size_t idx(int nu, int nv, int i, int j, int k)
{
    return ((size_t)k * (size_t)nv + (size_t)j) * (size_t)(nu + 1) + (size_t)i;
}

/* Three biharmonic functions of (u, v, w), 2*pi-periodic in v, and their Laplacians,
 * with harmonic parts g = sin(pi u) sinh(pi w) / sinh(pi), h = sin(pi w) sinh(pi u) /
 * sinh(pi) that the Coons blend of the faces does not reproduce:
 *   f0 = u sinh u cos v + u^3 + u w^2 + g      Lf0 = 2 cosh u cos v + 8 u
 *   f1 = w cosh 2w sin 2v + u^2 w + h          Lf1 = 4 sinh 2w sin 2v + 2 w
 *   f2 = w sinh u cos v + (u^2 + w^2) u w - g  Lf2 = 12 u w                     */
static double mf(int which, double u, double v, double w, double *lap)
{
    const double g = sin(M_PI * u) * sinh(M_PI * w) / sinh(M_PI);
    const double h = sin(M_PI * w) * sinh(M_PI * u) / sinh(M_PI);
    switch (which) {
    case 0:
        *lap = 2 * cosh(u) * cos(v) + 8 * u;
        return u * sinh(u) * cos(v) + u * u * u + u * w * w + g;
    case 1:
        *lap = 4 * sinh(2 * w) * sin(2 * v) + 2 * w;
        return w * cosh(2 * w) * sin(2 * v) + u * u * w + h;
    default:
        *lap = 12 * u * w;
        return w * sinh(u) * cos(v) + (u * u + w * w) * u * w - g;
    }
}

/* Max error of the solve of field `which` on an nu x 4nu x nu grid. */
static double manufactured_error(int which, int nu, pde_bw_solid_info *info)
{
    const int nv = 4 * nu, nw = nu;
    for (int k = 0; k <= nw; k++) {
        for (int j = 0; j < nv; j++) {
            for (int i = 0; i <= nu; i++) {
                double lap, x = mf(which, (double)i / nu, 2 * M_PI * j / nv, (double)k / nw, &lap);
                bool face = i == 0 || i == nu || k == 0 || k == nw;
                g_x[idx(nu, nv, i, j, k)] = face ? (pde_real)x : (pde_real)1e3;  /* junk inside */
                g_lap[idx(nu, nv, i, j, k)] = face ? (pde_real)lap : (pde_real)-7;
            }
        }
    }
    size_t need = pde_bw_solid_workspace_size(nu, nv, nw);
    assert_true(need > 0 && need <= sizeof g_work);
    assert_ok(pde_bw_solid_solve(nu, nv, nw, g_x, g_lap, 0, g_work, need, info));
    double err = 0;
    for (int k = 0; k <= nw; k++) {
        for (int j = 0; j < nv; j++) {
            for (int i = 0; i <= nu; i++) {
                double lap, x = mf(which, (double)i / nu, 2 * M_PI * j / nv, (double)k / nw, &lap);
                err = fmax(err, fabs((double)g_x[idx(nu, nv, i, j, k)] - x));
            }
        }
    }
    return err;
}

static void test_solver_reproduces_manufactured_biharmonic_at_second_order(void **state)
{
    for (int which = 0; which < 3; which++) {
        double prev = 0;
        for (int nu = 4; nu <= NU_MAX; nu *= 2) {
            pde_bw_solid_info info;
            double e = manufactured_error(which, nu, &info);
            print_message("  f%d (%s) grid %dx%dx%d: max error %.3g (ratio to the coarser "
                          "%.2f), %d V-cycles, %d levels, rate %.3f\n", which, TEST_REAL_NAME,
                          nu, 4 * nu, nu, e, prev > 0 ? prev / e : 0.0, info.cycles,
                          info.levels, (double)info.rate);
            if (prev > 0 && !(prev / e > 3.0)) {
                fail_msg("f%d: error %.3g at %d after %.3g at %d: ratio %.2f, expected about 4 "
                         "(second order)", which, e, nu, prev, nu / 2, prev / e);
            }
            prev = e;
        }
    }
}

static void test_multigrid_rate_per_cycle_is_bounded_independent_of_grid(void **state)
{
    int cycles[8] = {0}, n = 0;
    for (int nu = 8; nu <= NU_MAX; nu *= 2, n++) {
        pde_bw_solid_info info;
        (void)manufactured_error(0, nu, &info);
        cycles[n] = info.cycles;
        if (!(info.rate <= 0.25)) {
            fail_msg("grid %d: %.3f reduction per V-cycle, expected <= 0.25", nu, (double)info.rate);
        }
    }
    /* a fixed tolerance in about the same number of cycles on every grid */
    assert_true(cycles[n - 1] <= cycles[0] + 6);
}

/* A solid cylinder, radius R, height H: u = 0 the side, u = 1 the axis, w the height. */
static double cylinder_volume_error(int nv, double *fold)
{
    const int nu = 4, nw = 2;
    const double R = 3, H = 2;
    for (int k = 0; k <= nw; k++) {
        for (int j = 0; j < nv; j++) {
            for (int i = 0; i <= nu; i++) {
                double r = R * (1 - (double)i / nu), v = 2 * M_PI * j / nv;
                pde_real *X = g_xyz + 3 * idx(nu, nv, i, j, k);
                X[0] = (pde_real)(r * cos(v) + 10);
                X[1] = (pde_real)(r * sin(v) - 5);
                X[2] = (pde_real)(H * k / nw + 1);
            }
        }
    }
    pde_real mass, sv, fl;
    assert_ok(pde_bw_solid_mass(g_xyz, nu, nv, nw, PDE_R(2), &mass, &sv, &fl));
    *fold = fl;
    const double want = M_PI * R * R * H;
    assert_near(mass, 2 * fabs((double)sv), 1e-12 * want + 8 * EPS * want);
    return fabs((double)sv + want) / want;   /* u inward, v ccw, w up: negative */
}

static void test_mass_quadrature_converges_at_fourth_order_on_a_cylinder(void **state)
{
    double prev = 0, fold;
    for (int nv = 8; nv <= 64; nv *= 2) {
        double e = cylinder_volume_error(nv, &fold);
        print_message("  cylinder nv=%d (%s): volume error %.3g (ratio to the coarser %.1f)\n",
                      nv, TEST_REAL_NAME, e, prev > 0 ? prev / e : 0.0);
        assert_near(fold, 0, 1e3 * EPS);
        if (prev > 0 && prev > 1e4 * EPS) {
            assert_true(prev / e > 12);
        }
        prev = e;
    }
    assert_true(prev < 1e-5);
}

/* ---- a closed wound-like shape: bed and lid on the same margin ------------------------- */

static pde_real g_rem[2][24 * 64];
static pde_real g_bw_work[2 * 128];

static void wound(pde_bw_patch *bed, pde_bw_patch *lid, int M)
{
    pde_bw_plan plan;
    assert_ok(pde_bw_plan_init(&plan, PDE_R(0.7), 8, PDE_BW_POSITIONAL, PDE_R(1.0 / 3),
                               PDE_R(2.0 / 3)));
    static pde_real c[7][3 * 128];
    /* margin: a wavy oval on a limb of radius 50 mm (z = sqrt(50^2 - x^2) - 50) */
    const double rad[3] = {18, 12, 6}, depth[3] = {0, 3.0, 5.5};
    for (int j = 0; j < M; j++) {
        double v = 2 * M_PI * j / M;
        for (int r = 0; r < 3; r++) {
            double x = rad[r] * 1.2 * cos(v) * (1 + 0.08 * sin(3 * v));
            double y = rad[r] * 0.9 * sin(v) * (1 + 0.05 * cos(2 * v));
            double skin = sqrt(2500 - x * x) - 50;
            /* bed rings: below the skin; lid rings: on the skin */
            c[r][3 * j] = (pde_real)x;
            c[r][3 * j + 1] = (pde_real)y;
            c[r][3 * j + 2] = (pde_real)(skin - depth[r]);
            c[3 + r][3 * j] = (pde_real)x;
            c[3 + r][3 * j + 1] = (pde_real)y;
            c[3 + r][3 * j + 2] = (pde_real)skin;
        }
    }
    const pde_real deep[3] = {PDE_R(1), PDE_R(-0.5), PDE_R(-6.5)};
    const pde_real top[3] = {PDE_R(1), PDE_R(-0.5), (pde_real)(sqrt(2500 - 1.0) - 50)};
    pde_bw_curve b[4] = {{c[0], M}, {c[1], M}, {c[2], M}, {deep, 1}};
    pde_bw_curve l[4] = {{c[0], M}, {c[4], M}, {c[5], M}, {top, 1}};
    assert_ok(pde_bw_solve(&plan, b, 0, g_rem[0], sizeof g_rem[0], g_bw_work, sizeof g_bw_work, bed));
    assert_ok(pde_bw_solve(&plan, l, 0, g_rem[1], sizeof g_rem[1], g_bw_work, sizeof g_bw_work, lid));
}

static void test_solid_mass_equals_rho_times_enclosed_volume(void **state)
{
    pde_bw_patch bed, lid;
    wound(&bed, &lid, 64);
    const pde_bw_patch *set[2] = {&lid, &bed};
    const int orient[2] = {-1, 1};   /* X_u x X_v points down on both: out of the bed */
    pde_bw_props pr;
    assert_ok(pde_bw_properties(set, orient, 2, 0, 0, &pr));
    assert_true(pr.volume > 0);
    print_message("  bed + lid (%s): volume %.6g mm^3, closure %.3g\n", TEST_REAL_NAME,
                  (double)pr.volume, (double)pr.closure);
    assert_true(pr.closure < 1e-4);
    const pde_bw_patch *lp[1] = {&lid}, *bp[1] = {&bed};
    const pde_bw_chain lc = {lp, 1}, bc = {bp, 1};
    const pde_real rho = PDE_R(1.05e-3);   /* g/mm^3 */
    for (int nu = 8; nu <= NU_MAX && nu <= 16; nu *= 2) {
        const int nv = 4 * nu, nw = nu / 2;
        size_t need = pde_bw_solid_workspace_size(nu, nv, nw);
        assert_true(need > 0 && need <= sizeof g_work);
        pde_bw_solid_info info;
        assert_ok(pde_bw_solid_map(&lc, &bc, nu, nv, nw, g_xyz, g_work, need, &info));
        /* the map meets its faces: the bed at w = 1 (to rounding: the faces are
         * evaluated a ring at a time, pde_bw_eval_ring) */
        pde_bw_point pt;
        assert_ok(pde_bw_eval_grid(&bed, PDE_R(0.5), 3, nv, &pt));
        for (int c = 0; c < 3; c++) {
            assert_near(g_xyz[3 * idx(nu, nv, nu / 2, 3, nw) + (size_t)c], pt.X[c],
                        64 * (double)PDE_REAL_EPS * (double)bed.scale);
        }
        pde_real mass, sv, fold;
        assert_ok(pde_bw_solid_mass(g_xyz, nu, nv, nw, rho, &mass, &sv, &fold));
        const double want = (double)rho * (double)pr.volume;
        const double rel = fabs((double)mass - want) / want;
        print_message("  wound solid %dx%dx%d (%s): mass %.6g g vs rho*V %.6g g (%.3g%%), "
                      "volume %.5g mm^3, fold %.2g, %d cycles, rate %.3f\n", nu, nv, nw,
                      TEST_REAL_NAME, (double)mass, want, 100 * rel, (double)pr.volume,
                      (double)fold, info.cycles, (double)info.rate);
        if (!(rel <= 0.005)) {
            fail_msg("mass %.6g, expected rho * volume = %.6g within 0.5%% (off %.3g%%)",
                     (double)mass, want, 100 * rel);
        }
    }
}

static void test_two_patch_bed_chain_gives_the_same_mass(void **state)
{
    /* The bed split at u = 1/2 into two patches (the paper's Fig. 6). With u' = 2u the
     * PDE keeps its form with a' = a/2, so the two halves solved with a/2 through
     * curves of the one-patch bed are that same surface, and the chain's solid has the
     * same mass. */
    pde_bw_patch bed, lid;
    const int M = 64;
    wound(&bed, &lid, M);
    static pde_real cur[8][3 * 64];
    const double us[8] = {0, 1.0 / 6, 1.0 / 3, 0.5, 0.5, 2.0 / 3, 5.0 / 6, 1};
    for (int q = 0; q < 8; q++) {
        for (int j = 0; j < M; j++) {
            pde_bw_point pt;
            int err = pde_bw_eval_grid(&bed, (pde_real)us[q], j, M, &pt);
            assert_true(err == 0 || err == PDE_EDEGEN);
            for (int c = 0; c < 3; c++) {
                cur[q][3 * j + c] = q == 7 ? bed.end[1][c] : pt.X[c];
            }
        }
    }
    pde_bw_plan plan;
    assert_ok(pde_bw_plan_init(&plan, PDE_R(0.35), 8, PDE_BW_POSITIONAL, PDE_R(1.0 / 3),
                               PDE_R(2.0 / 3)));
    static pde_real rem[2][24 * 32];
    pde_bw_patch b1, b2;
    pde_bw_curve c1[4] = {{cur[0], M}, {cur[1], M}, {cur[2], M}, {cur[3], M}};
    pde_bw_curve c2[4] = {{cur[4], M}, {cur[5], M}, {cur[6], M}, {cur[7], 1}};
    assert_ok(pde_bw_solve(&plan, c1, 0, rem[0], sizeof rem[0], g_bw_work, sizeof g_bw_work, &b1));
    assert_ok(pde_bw_solve(&plan, c2, 0, rem[1], sizeof rem[1], g_bw_work, sizeof g_bw_work, &b2));
    double gap = 0;
    for (int q = 0; q <= 10; q++) {
        for (int j = 0; j < 13; j++) {
            pde_bw_point a, b, c;
            const pde_real u = (pde_real)(q / 10.0);
            assert_ok(pde_bw_eval_grid(&b1, u, j, 13, &a));
            assert_ok(pde_bw_eval_grid(&bed, (pde_real)(q / 20.0), j, 13, &b));
            int err = pde_bw_eval_grid(&b2, u, j, 13, &c);
            assert_true(err == 0 || err == PDE_EDEGEN);
            pde_bw_point d;
            err = pde_bw_eval_grid(&bed, (pde_real)(0.5 + q / 20.0), j, 13, &d);
            assert_true(err == 0 || err == PDE_EDEGEN);
            for (int k = 0; k < 3; k++) {
                gap = fmax(gap, fabs((double)a.X[k] - (double)b.X[k]));
                gap = fmax(gap, fabs((double)c.X[k] - (double)d.X[k]));
            }
        }
    }
    print_message("  two-patch bed (%s): max distance from the one-patch bed %.3g mm\n",
                  TEST_REAL_NAME, gap);
    assert_true(gap <= 1e4 * EPS * (double)bed.scale);
    const pde_bw_patch *lp[1] = {&lid}, *bp1[1] = {&bed}, *bp2[2] = {&b1, &b2};
    const pde_bw_chain lc = {lp, 1}, one = {bp1, 1}, two = {bp2, 2};
    const int nu = 8, nv = 32, nw = 4;
    size_t need = pde_bw_solid_workspace_size(nu, nv, nw);
    pde_real m1, m2;
    assert_ok(pde_bw_solid_map(&lc, &one, nu, nv, nw, g_xyz, g_work, need, NULL));
    assert_ok(pde_bw_solid_mass(g_xyz, nu, nv, nw, 1, &m1, NULL, NULL));
    assert_ok(pde_bw_solid_map(&lc, &two, nu, nv, nw, g_xyz, g_work, need, NULL));
    assert_ok(pde_bw_solid_mass(g_xyz, nu, nv, nw, 1, &m2, NULL, NULL));
    print_message("  one-patch bed %.8g, two-patch bed %.8g mm^3\n", (double)m1, (double)m2);
    assert_rel(m2, m1, 1e4 * EPS, 0);
}

static void test_solid_bad_inputs_get_their_codes(void **state)
{
    const int nu = 4, nv = 16, nw = 4;
    size_t need = pde_bw_solid_workspace_size(nu, nv, nw);
    assert_true(need > 0);
    assert_int_equal(pde_bw_solid_workspace_size(3, 16, 4), 0);
    assert_int_equal(pde_bw_solid_workspace_size(4, 2, 4), 0);
    assert_int_equal(pde_bw_solid_workspace_size(4, 15, 4), 0);
    for (int p = 0; p < (nu + 1) * nv * (nw + 1); p++) {
        g_x[p] = 1;
    }
    assert_int_equal(pde_bw_solid_solve(5, nv, nw, g_x, NULL, 0, g_work, need, NULL), PDE_EINVAL);
    assert_int_equal(pde_bw_solid_solve(nu, nv, nw, g_x, NULL, 0, g_work, need - 8, NULL), PDE_ENOSPC);
    assert_int_equal(pde_bw_solid_solve(nu, nv, nw, g_x, NULL, -1, g_work, need, NULL), PDE_EINVAL);
    assert_int_equal(pde_bw_solid_solve(nu, nv, nw, NULL, NULL, 0, g_work, need, NULL), PDE_EINVAL);
    g_x[idx(nu, nv, 0, 3, 2)] = (pde_real)NAN;    /* a face node */
    assert_int_equal(pde_bw_solid_solve(nu, nv, nw, g_x, NULL, 0, g_work, need, NULL), PDE_EDOM);
    g_x[idx(nu, nv, 0, 3, 2)] = 1;
    g_x[idx(nu, nv, 2, 3, 2)] = (pde_real)NAN;    /* interior: ignored, overwritten */
    pde_bw_solid_info info;
    assert_ok(pde_bw_solid_solve(nu, nv, nw, g_x, NULL, 0, g_work, need, &info));
    assert_near(g_x[idx(nu, nv, 2, 3, 2)], 1.0, 1e3 * EPS);
    /* mass */
    pde_real m;
    for (int p = 0; p < 3 * (nu + 1) * nv * (nw + 1); p++) {
        g_xyz[p] = 2;
    }
    assert_int_equal(pde_bw_solid_mass(g_xyz, nu, nv, nw, 1, &m, NULL, NULL), PDE_EDEGEN);
    assert_int_equal(pde_bw_solid_mass(g_xyz, nu, nv, nw, -1, &m, NULL, NULL), PDE_EINVAL);
    assert_int_equal(pde_bw_solid_mass(g_xyz, nu, nv, 3, 1, &m, NULL, NULL), PDE_EINVAL);
    g_xyz[17] = (pde_real)INFINITY;
    assert_int_equal(pde_bw_solid_mass(g_xyz, nu, nv, nw, 1, &m, NULL, NULL), PDE_EDOM);
    /* chains */
    pde_bw_patch bed, lid;
    wound(&bed, &lid, 32);
    const pde_bw_patch *lp[1] = {&lid};
    const pde_bw_chain good = {lp, 1}, empty = {lp, 0};
    assert_int_equal(pde_bw_solid_map(&good, &empty, nu, nv, nw, g_xyz, g_work, need, NULL), PDE_EINVAL);
    assert_int_equal(pde_bw_solid_map(&good, NULL, nu, nv, nw, g_xyz, g_work, need, NULL), PDE_EINVAL);
    assert_int_equal(pde_bw_solid_map(&good, &good, nu, nv, nw, g_xyz, g_work, need - 8, NULL), PDE_ENOSPC);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_solver_reproduces_manufactured_biharmonic_at_second_order),
        cmocka_unit_test(test_multigrid_rate_per_cycle_is_bounded_independent_of_grid),
        cmocka_unit_test(test_mass_quadrature_converges_at_fourth_order_on_a_cylinder),
        cmocka_unit_test(test_solid_mass_equals_rho_times_enclosed_volume),
        cmocka_unit_test(test_two_patch_bed_chain_gives_the_same_mass),
        cmocka_unit_test(test_solid_bad_inputs_get_their_codes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
