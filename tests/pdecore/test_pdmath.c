/* pdecore's elementary functions against the C library, in the build's pde_real. */
#include "testkit.h"
#include "pdecore/pdmath.h"

#if defined(PDE_REAL_FLOAT)
#define ULP_TOL 4.0
#define EPS 1.1920929e-07
#else
#define ULP_TOL 4.0
#define EPS 2.220446049250313e-16
#endif

/* the error of got against a double reference, in units of pde_real's epsilon
 * relative to max(|ref|, floor) */
static double err_ulp(double got, double ref, double floor_)
{
    double s = fabs(ref) > floor_ ? fabs(ref) : floor_;
    return fabs(got - ref) / (s * EPS);
}

static double lcg(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return (double)(*s >> 8) / 16777216.0;
}

static void check(const char *name, double worst, double tol)
{
    print_message("  %s (%s): worst %.2f eps\n", name, TEST_REAL_NAME, worst);
    if (!(worst <= tol)) {
        fail_msg("%s: worst error %.2f eps, allowed %.1f", name, worst, tol);
    }
}

static void test_sqrt_is_within_ulps_of_libm(void **state)
{
    uint32_t s = 1;
    double worst = 0, worst_soft = 0;
    for (int i = 0; i < 20000; i++) {
        double x = pow(10.0, -30.0 + 60.0 * lcg(&s));
        pde_real xr = (pde_real)x;
        double e = err_ulp((double)pde_sqrt(xr), sqrt((double)xr), 0);
        if (e > worst) {
            worst = e;
        }
        e = err_ulp((double)pde_sqrt_soft(xr), sqrt((double)xr), 0);
        if (e > worst_soft) {
            worst_soft = e;
        }
    }
    check("sqrt", worst, 1.0);
    check("sqrt_soft", worst_soft, 1.0);
    assert_true(pde_sqrt_soft(PDE_R(0)) == PDE_R(0));
    assert_true(pde_sqrt_soft(PDE_R(-1)) != pde_sqrt_soft(PDE_R(-1)));
    assert_true(pde_sqrt_soft(pde_inf()) == pde_inf());
    assert_true(pde_sqrt(PDE_R(0)) == PDE_R(0));
    assert_true(pde_sqrt(PDE_R(-1)) != pde_sqrt(PDE_R(-1)));
}

static void test_exp_and_log_are_within_ulps_of_libm(void **state)
{
    uint32_t s = 2;
    double we = 0, wl = 0;
    double lim = PDE_REAL_IS_FLOAT ? 80.0 : 700.0;
    for (int i = 0; i < 20000; i++) {
        pde_real x = (pde_real)(-lim + 2.0 * lim * lcg(&s));
        double e = err_ulp((double)pde_exp(x), exp((double)x), 0);
        if (e > we) {
            we = e;
        }
        pde_real y = (pde_real)pow(10.0, -30.0 + 60.0 * lcg(&s));
        double l = err_ulp((double)pde_log(y), log((double)y), 1.0);
        if (l > wl) {
            wl = l;
        }
    }
    check("exp", we, ULP_TOL);
    check("log", wl, ULP_TOL);
    assert_true(pde_exp(PDE_R(1000)) == pde_inf());
    assert_true(pde_exp(PDE_R(-1000)) == PDE_R(0));
    assert_true(pde_log(PDE_R(0)) == -pde_inf());
}

static void test_sin_cos_are_within_ulps_of_libm(void **state)
{
    uint32_t s = 3;
    double w = 0;
    for (int i = 0; i < 20000; i++) {
        pde_real x = (pde_real)(-100.0 + 200.0 * lcg(&s));
        pde_real sr, cr;
        pde_sincos(x, &sr, &cr);
        double e1 = err_ulp((double)sr, sin((double)x), 1.0);
        double e2 = err_ulp((double)cr, cos((double)x), 1.0);
        if (e1 > w) {
            w = e1;
        }
        if (e2 > w) {
            w = e2;
        }
    }
    check("sin/cos", w, ULP_TOL);
}

static void test_atan2_is_within_ulps_of_libm_in_every_quadrant(void **state)
{
    uint32_t s = 4;
    double w = 0;
    for (int i = 0; i < 20000; i++) {
        pde_real y = (pde_real)(-10.0 + 20.0 * lcg(&s));
        pde_real x = (pde_real)(-10.0 + 20.0 * lcg(&s));
        double e = err_ulp((double)pde_atan2(y, x), atan2((double)y, (double)x), 1.0);
        if (e > w) {
            w = e;
        }
    }
    check("atan2", w, ULP_TOL);
    assert_near(pde_atan2(PDE_R(0), PDE_R(-1)), M_PI, 4 * EPS);
    assert_near(pde_atan2(PDE_R(-1), PDE_R(0)), -M_PI / 2, 4 * EPS);
    assert_true(pde_atan2(PDE_R(0), PDE_R(0)) == PDE_R(0));
}

static void test_floor_and_round_match_libm(void **state)
{
    uint32_t s = 5;
    for (int i = 0; i < 10000; i++) {
        pde_real x = (pde_real)(-1e6 + 2e6 * lcg(&s));
        assert_true((double)pde_floor(x) == floor((double)x));
        assert_true((double)pde_round(x) == round((double)x));
    }
    assert_true(pde_floor(PDE_R(-0.5)) == PDE_R(-1));
    assert_true(pde_round(PDE_R(2.5)) == PDE_R(3));
    assert_true(pde_round(PDE_R(-2.5)) == PDE_R(-3));
}

static void test_isfinite_tells_nan_and_inf(void **state)
{
    assert_true(pde_isfinite(PDE_R(1)));
    assert_false(pde_isfinite(pde_nan()));
    assert_false(pde_isfinite(pde_inf()));
    assert_false(pde_isfinite(-pde_inf()));
    assert_near(pde_hypot(PDE_R(3e30), PDE_R(4e30)) / PDE_R(1e30), 5.0, 8 * EPS);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sqrt_is_within_ulps_of_libm),
        cmocka_unit_test(test_exp_and_log_are_within_ulps_of_libm),
        cmocka_unit_test(test_sin_cos_are_within_ulps_of_libm),
        cmocka_unit_test(test_atan2_is_within_ulps_of_libm_in_every_quadrant),
        cmocka_unit_test(test_floor_and_round_match_libm),
        cmocka_unit_test(test_isfinite_tells_nan_and_inf),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
