/*
 * Healing over time (fw/healing.h) on analytic series: exact exponentials (k, PAR at 3
 * and 4 weeks, closure), a shrinking circle (Gilman's parameter is its radius speed),
 * an outlier the robust fit must shrug off where least squares does not, the
 * literature's flags on either side of their thresholds, the propagated sd, and bad
 * input refused.
 */
#include "testkit.h"
#include "fw/healing.h"
#include "fw/store.h"

#include <string.h>

/* weekly visits of A(t) = a0 exp(-k t), perimeter of the circle of that area */
static int expo(fw_heal_point *v, int n, double a0, double k, double step, double rel_sd)
{
    for (int i = 0; i < n; i++) {
        double t = step * i, a = a0 * exp(-k * t);
        v[i] = (fw_heal_point){t, a, rel_sd * a, 0.5 * a, rel_sd * 0.5 * a, 2 * sqrt(M_PI * a), 0.2};
    }
    return n;
}

static void test_exact_exponential(void **state)
{
    (void)state;
    fw_heal_point v[6];
    expo(v, 6, 900.0, 0.03, 7.0, 0.01);
    fw_healing h;
    assert_int_equal(fw_healing_compute(v, 6, FW_AET_OTHER, &h), 0);
    assert_true(h.area_fit.ok);
    assert_near(h.area_fit.k, 0.03, 1e-12);
    assert_true(h.area_fit.k_lo < 0.03 && h.area_fit.k_hi > 0.03);
    /* the only spread is the visits' 1% sd: the interval is its propagation */
    double half = h.area_fit.k_hi - h.area_fit.k;
    assert_true(half > 0.0002 && half < 0.002);
    assert_near(h.volume_fit.k, 0.03, 1e-12);
    assert_near(h.par_percent, 100 * (1 - exp(-0.03 * 35)), 1e-9);
    assert_near(h.par_last_percent, 100 * (1 - exp(-0.03 * 7)), 1e-9);
    assert_near(h.par_4wk_percent, 100 * (1 - exp(-0.03 * 28)), 1e-9);
    assert_near(h.par_3wk_percent, 100 * (1 - exp(-0.03 * 21)), 1e-9);
    assert_near(h.volume_par_percent, h.par_percent, 1e-9);
    /* the curve reaches 2% of the first area at ln(50)/k */
    assert_near(h.closure_day, log(50.0) / 0.03, 1e-6);
    assert_true(h.closure_lo < h.closure_day && h.closure_hi > h.closure_day);
    assert_int_equal(h.on_track, -1);
    assert_null(h.flag);
    assert_int_equal(h.area_fit.outliers, 0);
}

static void test_par_sd_propagated(void **state)
{
    (void)state;
    fw_heal_point v[2] = {{0, 100, 1, 10, 0.1, 40, 0.2}, {10, 50, 1, 5, 0.1, 30, 0.2}};
    fw_healing h;
    assert_int_equal(fw_healing_compute(v, 2, FW_AET_OTHER, &h), 0);
    assert_near(h.par_percent, 50.0, 1e-12);
    assert_near(h.par_sd, sqrt(1.0 + 0.25), 1e-12);
    /* Gilman: 50 mm² / 35 mm / 10 days */
    assert_near(h.gilman_mm_per_day, 50.0 / 35.0 / 10.0, 1e-12);
    assert_true(h.gilman_sd > 0);
    /* two visits: no fit, no closure */
    assert_false(h.area_fit.ok);
    assert_true(isnan(h.closure_day));
    assert_true(isnan(h.par_4wk_percent));
}

static void test_gilman_circle(void **state)
{
    (void)state;
    /* a circle whose margin advances 0.15 mm/day: Gilman's parameter is that speed */
    fw_heal_point v[5];
    for (int i = 0; i < 5; i++) {
        double r = 15.0 - 0.15 * 7 * i;
        v[i] = (fw_heal_point){7.0 * i, M_PI * r * r, 1, 100, 1, 2 * M_PI * r, 0.1};
    }
    fw_healing h;
    assert_int_equal(fw_healing_compute(v, 5, FW_AET_PRESSURE, &h), 0);
    assert_near(h.gilman_mm_per_day, 0.15, 1e-12);
}

static void test_interpolated_4wk(void **state)
{
    (void)state;
    /* visits on days 0, 20, 30: day 28 is 4/5 of the way from 20 to 30 */
    fw_heal_point v[3] = {{0, 400, 4, 0, 0, 70, 1}, {20, 300, 3, 0, 0, 60, 1}, {30, 200, 2, 0, 0, 50, 1}};
    fw_healing h;
    assert_int_equal(fw_healing_compute(v, 3, FW_AET_DIABETIC_FOOT, &h), 0);
    double a28 = 0.2 * 300 + 0.8 * 200;
    assert_near(h.par_4wk_percent, 100 * (1 - a28 / 400), 1e-9);
    assert_near(h.par_3wk_percent, 100 * (1 - (0.9 * 300 + 0.1 * 200) / 400), 1e-9);
    /* 45% < 50% at 4 weeks: a diabetic foot ulcer is not on track */
    assert_int_equal(h.on_track, 0);
    assert_non_null(h.flag);
    assert_non_null(strstr(h.flag, "Sheehan"));
    /* visits too far from day 28 (0 and 60): no figure rather than a guess */
    fw_heal_point w[2] = {{0, 400, 4, 0, 0, 70, 1}, {60, 100, 3, 0, 0, 40, 1}};
    assert_int_equal(fw_healing_compute(w, 2, FW_AET_DIABETIC_FOOT, &h), 0);
    assert_true(isnan(h.par_4wk_percent));
    assert_int_equal(h.on_track, -1);
}

static void test_flags(void **state)
{
    (void)state;
    fw_heal_point v[6];
    fw_healing h;
    /* diabetic foot: k = 0.03 gives 56.8% at 4 weeks (on track); 0.02 gives 42.9% */
    expo(v, 6, 500, 0.03, 7, 0.01);
    fw_healing_compute(v, 6, FW_AET_DIABETIC_FOOT, &h);
    assert_int_equal(h.on_track, 1);
    assert_null(h.flag);
    expo(v, 6, 500, 0.02, 7, 0.01);
    fw_healing_compute(v, 6, FW_AET_DIABETIC_FOOT, &h);
    assert_int_equal(h.on_track, 0);
    /* venous: 40% by week 3; k = 0.025 gives 40.8%, 0.024 gives 39.6% */
    expo(v, 6, 500, 0.025, 7, 0.01);
    fw_healing_compute(v, 6, FW_AET_VENOUS, &h);
    assert_int_equal(h.on_track, 1);
    expo(v, 6, 500, 0.024, 7, 0.01);
    fw_healing_compute(v, 6, FW_AET_VENOUS, &h);
    assert_int_equal(h.on_track, 0);
    assert_non_null(strstr(h.flag, "Phillips"));
    /* other aetiologies: the figure, no rule */
    fw_healing_compute(v, 6, FW_AET_SURGICAL, &h);
    assert_int_equal(h.on_track, -1);
    assert_null(h.rule);
    assert_true(isfinite(h.par_4wk_percent));
}

static void test_outlier(void **state)
{
    (void)state;
    fw_heal_point v[7];
    expo(v, 7, 800, 0.03, 7, 0.01);
    v[2].area_mm2 *= 1.6; /* a margin traced round the wrong edge */
    fw_healing h;
    assert_int_equal(fw_healing_compute(v, 7, FW_AET_OTHER, &h), 0);
    assert_near(h.area_fit.k, 0.03, 0.0005);
    assert_int_equal(h.area_fit.outliers, 1);
    assert_true(h.area_fit.k_lo < 0.03 && h.area_fit.k_hi > 0.03);
    /* least squares (every weight 1) would be pulled well off: the test can tell */
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (int i = 0; i < 7; i++) {
        double y = log(v[i].area_mm2);
        sx += v[i].day;
        sy += y;
        sxx += v[i].day * v[i].day;
        sxy += v[i].day * y;
    }
    double ls_k = -(7 * sxy - sx * sy) / (7 * sxx - sx * sx);
    assert_true(fabs(ls_k - 0.03) > 0.002);
}

static void test_noisy_interval_covers(void **state)
{
    (void)state;
    /* 3% multiplicative noise (deterministic pattern): the interval widens and still
     * holds the true rate */
    static const double e[6] = {0.03, -0.025, 0.01, -0.03, 0.02, -0.005};
    fw_heal_point v[6];
    expo(v, 6, 600, 0.04, 7, 0.01);
    for (int i = 0; i < 6; i++) {
        v[i].area_mm2 *= exp(e[i]);
    }
    fw_healing h;
    fw_healing_compute(v, 6, FW_AET_OTHER, &h);
    assert_true(h.area_fit.k_lo < 0.04 && h.area_fit.k_hi > 0.04);
    assert_near(h.area_fit.k, 0.04, 0.003);
}

static void test_refused(void **state)
{
    (void)state;
    fw_heal_point v[3];
    expo(v, 3, 100, 0.03, 7, 0.01);
    fw_healing h;
    v[2].day = 3; /* out of order */
    assert_int_equal(fw_healing_compute(v, 3, FW_AET_OTHER, &h), FW_EINVAL);
    expo(v, 3, 100, 0.03, 7, 0.01);
    v[1].area_mm2 = NAN;
    assert_int_equal(fw_healing_compute(v, 3, FW_AET_OTHER, &h), FW_EINVAL);
    assert_true(isnan(h.par_percent));
    assert_int_equal(fw_healing_compute(NULL, 2, FW_AET_OTHER, &h), FW_EINVAL);
    /* one visit: nothing to compare, no error */
    assert_int_equal(fw_healing_compute(v, 1, FW_AET_OTHER, &h), 0);
    assert_true(isnan(h.par_percent));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_exact_exponential), cmocka_unit_test(test_par_sd_propagated),
        cmocka_unit_test(test_gilman_circle),     cmocka_unit_test(test_interpolated_4wk),
        cmocka_unit_test(test_flags),             cmocka_unit_test(test_outlier),
        cmocka_unit_test(test_noisy_interval_covers), cmocka_unit_test(test_refused),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
