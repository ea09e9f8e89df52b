/* pdecore/forecast: the margin's PDE against closed-form solutions, the fit's recovery of
 * known parameters, the forecast of an analytic shrinking shape, and the refusals. */
#include "testkit.h"
#include "pdecore/forecast.h"
#include "pdecore/pdmath.h"

#define M 64
#define NV 8

#if defined(PDE_REAL_FLOAT)
#define TOL_EVOLVE 2e-4
#define TOL_P 0.03
#else
#define TOL_EVOLVE 2e-6
#define TOL_P 0.01
#endif

static double g_work[120000];
static pde_real g_r[NV * M], g_day[NV], g_out[M], g_lo[M], g_hi[M], g_truth[M];

static double lcg(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return (double)(*s >> 8) / 16777216.0;
}

/* a circle: r_t = -c r - w0 - beta / r has the closed forms below for one term at a time */
static void test_circle_evolves_as_its_closed_forms(void **state)
{
    pde_real r0[M], r1[M];
    const double R = 12;
    for (int j = 0; j < M; j++) {
        r0[j] = PDE_R(R);
    }
    size_t need = pde_forecast_workspace_size(1, M, NULL);
    assert_true(need > 0 && need <= sizeof g_work);
    /* advance alone: R - w t */
    pde_real p[9] = {0, 0, PDE_R(0.2), 0, 0, 0, 0, 0, 0};
    assert_ok(pde_forecast_evolve(r0, M, 3, p, PDE_R(14), 0, r1, g_work, sizeof g_work));
    for (int j = 0; j < M; j++) {
        assert_rel(r1[j], R - 0.2 * 14, TOL_EVOLVE, 1);
    }
    /* curve shortening alone: r^2 = R^2 - 2 beta t */
    pde_real pb[9] = {0, PDE_R(1.5), 0, 0, 0, 0, 0, 0, 0};
    assert_ok(pde_forecast_evolve(r0, M, 3, pb, PDE_R(20), PDE_R(0.01), r1, g_work, sizeof g_work));
    for (int j = 0; j < M; j++) {
        assert_rel(r1[j], sqrt(R * R - 2 * 1.5 * 20), 1e-4, 1);
    }
    /* contraction and advance: (R + w/c) e^{-ct} - w/c */
    pde_real pc[9] = {PDE_R(0.01), 0, PDE_R(0.1), 0, 0, 0, 0, 0, 0};
    assert_ok(pde_forecast_evolve(r0, M, 3, pc, PDE_R(30), PDE_R(0.05), r1, g_work, sizeof g_work));
    double want = (R + 10) * exp(-0.3) - 10;
    for (int j = 0; j < M; j++) {
        assert_rel(r1[j], want, 1e-4, 1);
    }
}

/* A shifted circle has r(theta) = d cos theta + sqrt(R^2 - d^2 sin^2 theta) about the
 * origin; advancing every point of it by w t along the normal keeps it a circle of radius
 * R - w t about the same centre: the discrete PDE must follow it. */
static void test_shifted_circle_advances_along_its_normal(void **state)
{
    pde_real r0[M], r1[M];
    const double R = 10, d = 3, w = 0.15, t = 20;
    for (int j = 0; j < M; j++) {
        double th = 2 * M_PI * j / M, s = sin(th);
        r0[j] = (pde_real)(d * cos(th) + sqrt(R * R - d * d * s * s));
    }
    pde_real p[9] = {0, 0, (pde_real)w, 0, 0, 0, 0, 0, 0};
    assert_ok(pde_forecast_evolve(r0, M, 3, p, (pde_real)t, PDE_R(0.05), r1, g_work, sizeof g_work));
    double Rt = R - w * t, worst = 0;
    for (int j = 0; j < M; j++) {
        double th = 2 * M_PI * j / M, s = sin(th);
        double want = d * cos(th) + sqrt(Rt * Rt - d * d * s * s);
        worst = fmax(worst, fabs(r1[j] - want));
    }
    print_message("  shifted circle after %.0f days: worst radius error %.2e mm (%s)\n", t, worst,
                  TEST_REAL_NAME);
    /* second order in the angle step: 64 samples, R = 10: a few hundredths of a mm */
    assert_true(worst < 0.05);
}

/* a series made by the PDE with known parameters (fine steps) is fitted back */
static void make_series(const pde_real *p, double noise_mm, uint32_t seed)
{
    uint32_t s = seed;
    pde_real r[M];
    for (int j = 0; j < M; j++) {
        double th = 2 * M_PI * j / M;
        r[j] = (pde_real)(16 + 3 * cos(2 * th - 0.4) + 1.2 * sin(3 * th) + 0.8 * cos(th));
    }
    for (int i = 0; i < NV; i++) {
        g_day[i] = (pde_real)(7 * i);
        if (i > 0) {
            assert_ok(pde_forecast_evolve(r, M, 3, p, PDE_R(7), PDE_R(0.02), r, g_work, sizeof g_work));
        }
        for (int j = 0; j < M; j++) {
            g_r[i * M + j] = (pde_real)(r[j] + noise_mm * (2 * lcg(&s) - 1));
        }
    }
}

static void test_fit_recovers_known_parameters(void **state)
{
    const pde_real p[9] = {PDE_R(0.008), PDE_R(0.6), PDE_R(0.12), PDE_R(0.04), PDE_R(-0.03),
                           PDE_R(0.02), 0, 0, PDE_R(0.01)};
    make_series(p, 0, 1);
    pde_forecast_series s = {NV - 1, M, g_day, g_r, NULL, NULL, NULL, NULL};
    size_t need = pde_forecast_workspace_size(NV, M, NULL);
    assert_true(need > 0 && need <= sizeof g_work);
    pde_forecast_fit f;
    /* the margins' harmonics up to 24 and the series' own time step: the fit then sees
     * the series as it was made, and only its parameters are left to find */
    pde_forecast_params pp = {0, 24, 0, PDE_R(0.02)};
    assert_ok(pde_forecast_fit_series(&s, &pp, g_work, sizeof g_work, &f));
    print_message("  fit: c %.5f beta %.4f w0 %.4f w1 %.4f %.4f w2 %.4f %.4f (truth 0.008 0.6 0.12 "
                  "0.04 -0.03 0.02 0); rms %.2e mm after %d steps (collocation %.2e)\n",
                  (double)f.p[0], (double)f.p[1], (double)f.p[2], (double)f.p[3], (double)f.p[4],
                  (double)f.p[5], (double)f.p[6], (double)f.rms_mm, f.iterations,
                  (double)f.collocation_rms_mm);
    /* the speeds round the margin: w0 + c r + beta kappa at the mean radius is what
     * the series pins down; each parameter within its tolerance */
    assert_near(f.p[2], p[2], 0.01);
    for (int k = 3; k < 9; k++) {
        assert_near(f.p[k], p[k], 0.005);
    }
    assert_near(f.p[0], p[0], 0.002);
    assert_near(f.p[1], p[1], 0.15);
    assert_true(f.rms_mm < (PDE_REAL_IS_FLOAT ? 0.01 : 1e-3));
    assert_true(f.rms_mm <= f.collocation_rms_mm * 1.0001);
    /* the left-out last visit, one week ahead */
    pde_forecast_out o = {g_out, g_lo, g_hi, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    assert_ok(pde_forecast_predict(&s, &f, g_day[NV - 1], g_work, sizeof g_work, &o));
    double worst = 0;
    for (int j = 0; j < M; j++) {
        /* a compare, not fmax: aarch64 gcc 12's vectoriser fails on the float build's fmax
         * reduction here (an internal compiler error) */
        double e = fabs((double)g_out[j] - (double)g_r[(NV - 1) * M + j]);
        if (e > worst) {
            worst = e;
        }
    }
    print_message("  one week ahead: worst radius error %.3e mm\n", worst);
    assert_true(worst < TOL_P * 10);
    double at = pde_forecast_polar_area(g_r + (NV - 1) * M, M);
    assert_rel(o.area_mm2, at, 0.005, 1);
}

/* An analytic shrinking shape the model does not contain exactly: an ellipse whose axes
 * fall linearly, a(t) = a0 - v t, b(t) = b0 - v t. A week ahead the forecast is within
 * 1% of its area and 0.1 mm of its radius; the exponential of the areas alone is not. */
static void test_forecast_of_a_shrinking_ellipse(void **state)
{
    const double a0 = 22, b0 = 14, v = 0.15;
    for (int i = 0; i < NV; i++) {
        double t = 7.0 * i, a = a0 - v * t, b = b0 - v * t;
        g_day[i] = (pde_real)t;
        for (int j = 0; j < M; j++) {
            double th = 2 * M_PI * j / M, c = cos(th), s = sin(th);
            double r = a * b / sqrt(b * b * c * c + a * a * s * s);
            if (i < NV - 1) {
                g_r[i * M + j] = (pde_real)r;
            } else {
                g_truth[j] = (pde_real)r;
            }
        }
    }
    /* visits 0..5, forecast day 42 */
    pde_forecast_series s = {NV - 2, M, g_day, g_r, NULL, NULL, NULL, NULL};
    pde_forecast_fit f;
    assert_ok(pde_forecast_fit_series(&s, NULL, g_work, sizeof g_work, &f));
    pde_forecast_out o = {g_out, g_lo, g_hi, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    double day = 7.0 * (NV - 2);
    assert_ok(pde_forecast_predict(&s, &f, (pde_real)day, g_work, sizeof g_work, &o));
    double A = M_PI * (a0 - v * day) * (b0 - v * day), worst = 0;
    for (int j = 0; j < M; j++) {
        double th = 2 * M_PI * j / M, c = cos(th), sn = sin(th);
        double a = a0 - v * day, b = b0 - v * day;
        worst = fmax(worst, fabs(g_out[j] - a * b / sqrt(b * b * c * c + a * a * sn * sn)));
    }
    /* the exponential through the areas of visits 0..5 */
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (int i = 0; i < NV - 2; i++) {
        double t = 7.0 * i, y = log(M_PI * (a0 - v * t) * (b0 - v * t));
        sx += t;
        sy += y;
        sxx += t * t;
        sxy += t * y;
    }
    double n = NV - 2, k = (n * sxy - sx * sy) / (n * sxx - sx * sx), c0 = (sy - k * sx) / n;
    double aexp = exp(c0 + k * day);
    /* the polygon's area of the true ellipse, the scale the forecast uses */
    double ap = M_PI * (a0 - v * (day - 7)) * (b0 - v * (day - 7));
    double pl = pde_forecast_polar_area(g_r + (NV - 3) * M, M);
    double fc = o.area_mm2 * ap / pl; /* the forecast on the true-area scale */
    print_message("  ellipse: forecast area %.2f, truth %.2f (%.2f%%), exponential %.2f (%.2f%%); "
                  "worst radius %.3f mm; band %.1f..%.1f\n",
                  fc, A, 100 * (fc - A) / A, aexp, 100 * (aexp - A) / A, worst, (double)o.area_lo,
                  (double)o.area_hi);
    assert_rel(fc, A, 0.01, 1);
    assert_true(fabs(fc - A) < fabs(aexp - A));
    assert_true(worst < 0.1);
    assert_true(o.area_lo <= o.area_mm2 && o.area_hi >= o.area_mm2);
    assert_near(o.horizon_days, 7, 1e-6);
}

static void test_depth_and_volume_follow_the_radius(void **state)
{
    const pde_real p[9] = {PDE_R(0.01), 0, PDE_R(0.1), 0, 0, 0, 0, 0, 0};
    make_series(p, 0, 2);
    pde_real depth[NV], vol[NV], area[NV];
    for (int i = 0; i < NV; i++) {
        double A = pde_forecast_polar_area(g_r + i * M, M), R = sqrt(A / M_PI);
        area[i] = (pde_real)A;
        depth[i] = (pde_real)(0.25 * R);      /* depth proportional to the radius */
        vol[i] = (pde_real)(0.5 * A * depth[i]);
    }
    pde_forecast_series s = {NV - 1, M, g_day, g_r, area, NULL, depth, vol};
    pde_forecast_fit f;
    assert_ok(pde_forecast_fit_series(&s, NULL, g_work, sizeof g_work, &f));
    assert_near(f.depth_gamma, 1, 0.02);
    pde_forecast_out o = {g_out, NULL, NULL, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    assert_ok(pde_forecast_predict(&s, &f, g_day[NV - 1], g_work, sizeof g_work, &o));
    assert_rel(o.depth_mm, depth[NV - 1], 0.01, 1);
    assert_rel(o.volume_mm3, vol[NV - 1], 0.02, 1);
    assert_true(o.volume_lo < o.volume_mm3 && o.volume_hi > o.volume_mm3);
    /* without depths and volumes they are unknown */
    pde_forecast_series s2 = {NV - 1, M, g_day, g_r, NULL, NULL, NULL, NULL};
    assert_ok(pde_forecast_fit_series(&s2, NULL, g_work, sizeof g_work, &f));
    assert_ok(pde_forecast_predict(&s2, &f, g_day[NV - 1], g_work, sizeof g_work, &o));
    assert_true(o.depth_mm != o.depth_mm && o.volume_mm3 != o.volume_mm3);
}

static void test_band_widens_with_the_horizon_and_noise(void **state)
{
    const pde_real p[9] = {PDE_R(0.005), PDE_R(0.3), PDE_R(0.1), PDE_R(0.03), 0, 0, 0, 0, 0};
    make_series(p, 0.2, 3);
    pde_forecast_series s = {NV, M, g_day, g_r, NULL, NULL, NULL, NULL};
    pde_forecast_fit f;
    assert_ok(pde_forecast_fit_series(&s, NULL, g_work, sizeof g_work, &f));
    pde_forecast_out o1 = {g_out, g_lo, g_hi, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    assert_ok(pde_forecast_predict(&s, &f, g_day[NV - 1] + 7, g_work, sizeof g_work, &o1));
    double w1 = (double)((o1.area_hi - o1.area_lo) / o1.area_mm2), r1 = (double)(g_hi[0] - g_lo[0]);
    assert_ok(pde_forecast_predict(&s, &f, g_day[NV - 1] + 21, g_work, sizeof g_work, &o1));
    double w3 = (double)((o1.area_hi - o1.area_lo) / o1.area_mm2), r3 = (double)(g_hi[0] - g_lo[0]);
    print_message("  band: rates %.3g mm/day %.3g /day; area %.1f\n", (double)f.radius_rate_sd,
                  (double)f.log_area_rate_sd, (double)o1.area_mm2);
    print_message("  band: relative area width %.4f at 7 d, %.4f at 21 d; radius %.3f, %.3f mm\n", w1, w3,
                  r1, r3);
    assert_true(w1 > 0 && w3 > 2 * w1);
    assert_true(r1 > 0 && r3 > 2.5 * r1);
    /* noisier visits, wider band at the same horizon */
    make_series(p, 0.6, 3);
    pde_forecast_fit f2;
    assert_ok(pde_forecast_fit_series(&s, NULL, g_work, sizeof g_work, &f2));
    assert_true(f2.radius_rate_sd > f.radius_rate_sd);
}

static void test_refusals(void **state)
{
    const pde_real p[9] = {0, 0, PDE_R(0.1), 0, 0, 0, 0, 0, 0};
    make_series(p, 0, 4);
    pde_forecast_fit f;
    /* two visits are not a series; three on two days neither */
    pde_forecast_series s = {2, M, g_day, g_r, NULL, NULL, NULL, NULL};
    assert_int_equal(pde_forecast_fit_series(&s, NULL, g_work, sizeof g_work, &f), PDE_EEMPTY);
    pde_real days[3] = {0, 7, 7};
    s.n = 3;
    s.day = days;
    assert_int_equal(pde_forecast_fit_series(&s, NULL, g_work, sizeof g_work, &f), PDE_EEMPTY);
    days[2] = 5;
    assert_int_equal(pde_forecast_fit_series(&s, NULL, g_work, sizeof g_work, &f), PDE_EORDER);
    s.day = g_day;
    g_r[M + 3] = pde_nan();
    assert_int_equal(pde_forecast_fit_series(&s, NULL, g_work, sizeof g_work, &f), PDE_EDOM);
    g_r[M + 3] = PDE_R(-1);
    assert_int_equal(pde_forecast_fit_series(&s, NULL, g_work, sizeof g_work, &f), PDE_EDOM);
    make_series(p, 0, 4);
    assert_int_equal(pde_forecast_fit_series(&s, NULL, g_work, 100, &f), PDE_ENOSPC);
    s.samples = 63;
    assert_int_equal(pde_forecast_fit_series(&s, NULL, g_work, sizeof g_work, &f), PDE_EINVAL);
    assert_int_equal(pde_forecast_workspace_size(3, 63, NULL), 0);
    assert_int_equal(pde_forecast_workspace_size(3, 8, NULL), 0);
    pde_forecast_params bad = {9, 0, 0, 0};
    assert_int_equal(pde_forecast_workspace_size(3, M, &bad), 0);
    s.samples = M;
    assert_ok(pde_forecast_fit_series(&s, NULL, g_work, sizeof g_work, &f));
    pde_forecast_out o = {g_out, NULL, NULL, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    assert_int_equal(pde_forecast_predict(&s, &f, g_day[2] - 1, g_work, sizeof g_work, &o), PDE_EINVAL);
    assert_int_equal(pde_forecast_predict(&s, &f, pde_nan(), g_work, sizeof g_work, &o), PDE_EDOM);
}

static void test_polygon_helpers(void **state)
{
    /* a square 4 x 2 at (10, 20), and a regular 360-gon of radius 5 */
    pde_real sq[8] = {8, 19, 12, 19, 12, 21, 8, 21}, cx, cy, a;
    assert_ok(pde_forecast_polygon_centroid(sq, 4, &cx, &cy, &a));
    assert_near(cx, 10, 1e-5);
    assert_near(cy, 20, 1e-5);
    assert_near(a, 8, 1e-5);
    static pde_real ring[720];
    for (int i = 0; i < 360; i++) {
        ring[2 * i] = (pde_real)(3 + 5 * cos(2 * M_PI * i / 360));
        ring[2 * i + 1] = (pde_real)(-1 + 5 * sin(2 * M_PI * i / 360));
    }
    pde_real r[M];
    assert_ok(pde_forecast_polar_from_polygon(ring, 360, 3, -1, M, r));
    for (int j = 0; j < M; j++) {
        assert_near(r[j], 5, 2e-4);
    }
    assert_rel(pde_forecast_polar_area(r, M), M * 12.5 * sin(2 * M_PI / M), 1e-4, 1);
    assert_int_equal(pde_forecast_polar_from_polygon(ring, 360, 30, -1, M, r), PDE_EDEGEN);
    pde_real line[6] = {0, 0, 1, 1, 2, 2};
    assert_int_equal(pde_forecast_polygon_centroid(line, 3, &cx, &cy, &a), PDE_EDEGEN);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_circle_evolves_as_its_closed_forms),
        cmocka_unit_test(test_shifted_circle_advances_along_its_normal),
        cmocka_unit_test(test_fit_recovers_known_parameters),
        cmocka_unit_test(test_forecast_of_a_shrinking_ellipse),
        cmocka_unit_test(test_depth_and_volume_follow_the_radius),
        cmocka_unit_test(test_band_widens_with_the_horizon_and_noise),
        cmocka_unit_test(test_refusals),
        cmocka_unit_test(test_polygon_helpers),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
