/*
 * Ground truth: the numerical integration against closed forms computed here
 * (half-ellipsoid in a plane and on a limb, flat-bottomed crater, ellipse perimeter by
 * the arithmetic-geometric mean, spheroid areas), step halving within the stated
 * error for every built-in scene, and the outline's jitter.
 */
#include "testkit.h"

#include <stdlib.h>
#include <string.h>

#include "sim/scene.h"
#include "sim/truth.h"

static void prepared(const char *name, sim_scene *sc)
{
    assert_int_equal(sim_scene_builtin(name, sc), 0);
    char err[256];
    if (sim_scene_prepare(sc, err, sizeof err) != 0) {
        fail_msg("%s: %s", name, err);
    }
}

/* perimeter of an ellipse with semi-axes a, b by Gauss's AGM series:
 * P = pi (a + b) ... computed as 2 pi / M(a, b) * (a^2 - sum 2^(n-1) c_n^2) */
static double ellipse_perimeter_agm(double a, double b)
{
    double x = a, y = b, sum = 0.5 * (a * a - b * b), pw = 0.5;
    for (int i = 0; i < 60 && fabs(x - y) > 1e-16 * x; i++) {
        double c = 0.5 * (x - y);
        double nx = 0.5 * (x + y), ny = sqrt(x * y);
        pw *= 2.0;
        sum += pw * c * c;
        x = nx;
        y = ny;
    }
    return 2.0 * M_PI * (a * a - sum) / x;
}

static void test_ellipse_perimeter_and_ellipsoid_area_formulas(void **state)
{
    /* the test's AGM against the library's Carlson form, and circles */
    assert_near(ellipse_perimeter_agm(5, 5), 2 * M_PI * 5, 1e-12);
    assert_rel(4 * 15 * sim_ellip_e(sqrt(1 - (10.0 / 15) * (10.0 / 15))), ellipse_perimeter_agm(15, 10), 1e-13, 0);
    assert_rel(4 * 20 * sim_ellip_e(sqrt(1 - 0.01)), ellipse_perimeter_agm(20, 2), 1e-13, 0);
    /* sphere, and spheroids in closed form */
    assert_rel(sim_ellipsoid_area(7, 7, 7), 4 * M_PI * 49, 1e-14, 0);
    double a = 10, c = 4; /* oblate: a = b > c */
    double e = sqrt(1 - c * c / (a * a));
    double oblate = 2 * M_PI * a * a * (1 + (1 - e * e) / e * atanh(e));
    assert_rel(sim_ellipsoid_area(a, a, c), oblate, 1e-12, 0);
    a = 4;
    c = 10; /* prolate: a = b < c */
    e = sqrt(1 - a * a / (c * c));
    double prolate = 2 * M_PI * a * a * (1 + c / (a * e) * asin(e));
    assert_rel(sim_ellipsoid_area(a, a, c), prolate, 1e-12, 0);
}

static void test_bowl_plane_truth_equals_closed_forms(void **state)
{
    sim_scene sc;
    prepared("bowl-plane", &sc);
    double A = sc.margin.a_mm, B = sc.margin.b_mm, C = sc.profile.depth_mm;
    sim_truth num, t;
    assert_ok(sim_truth_compute(&sc, SIM_TRUTH_RES_DEFAULT, SIM_TRUTH_NUMERIC, &num));
    assert_ok(sim_truth_compute(&sc, SIM_TRUTH_RES_DEFAULT, 0, &t));
    const sim_metrics *m = &num.m;
    assert_rel(m->area_mm2, M_PI * A * B, 1e-10, 0);
    assert_rel(m->projected_area_mm2, M_PI * A * B, 1e-10, 0);
    assert_rel(m->volume_mm3, 2 * M_PI * A * B * C / 3, 1e-10, 0);
    assert_near(m->raised_volume_mm3, 0, 1e-12);
    assert_near(m->max_depth_mm, C, 1e-9);
    assert_rel(m->mean_depth_mm, 2 * C / 3, 1e-10, 0);
    assert_rel(m->perimeter_mm, ellipse_perimeter_agm(A, B), 1e-10, 0);
    assert_near(m->length_mm, 2 * A, 1e-9);
    assert_near(m->width_mm, 2 * B, 1e-9);
    /* the bed of a half-ellipsoid is half the ellipsoid's area */
    assert_rel(m->bed_area_mm2, 0.5 * sim_ellipsoid_area(A, B, C), 1e-9, 0);
    /* and the default truth takes the closed forms, each within its stated error of
     * the integration */
    assert_rel(t.m.volume_mm3, 2 * M_PI * A * B * C / 3, 1e-14, 0);
    assert_true(t.closed & SIM_CLOSED_VOLUME);
    assert_true(t.closed & SIM_CLOSED_BED);
    for (int i = 0; i < SIM_NMETRICS; i++) {
        double d = fabs(sim_metric_get(&t.m, i) - sim_metric_get(&num.m, i));
        if (!(d <= sim_metric_get(&num.err, i))) {
            fail_msg("%s: closed form %.12g, integrated %.12g: off by %.3g, stated error %.3g",
                     sim_metric_key(i), sim_metric_get(&t.m, i), sim_metric_get(&num.m, i), d,
                     sim_metric_get(&num.err, i));
        }
    }
}

static void test_bowl_on_limb_volume_has_the_curvature_term(void **state)
{
    sim_scene sc;
    prepared("bowl-limb", &sc);
    double A = sc.margin.a_mm, B = sc.margin.b_mm, C = sc.profile.depth_mm, R = sc.surface.radius_mm;
    sim_truth t;
    assert_ok(sim_truth_compute(&sc, SIM_TRUTH_RES_DEFAULT, SIM_TRUTH_NUMERIC, &t));
    /* (s, t) are isometric on a cylinder: the lid area is pi A B; the volume element
     * (1 - h/R) dh dA integrates to V = 2 pi A B C/3 - pi A B C^2/(4 R) */
    assert_rel(t.m.area_mm2, M_PI * A * B, 1e-10, 0);
    assert_rel(t.m.perimeter_mm, ellipse_perimeter_agm(fmax(A, B), fmin(A, B)), 1e-10, 0);
    double V = 2 * M_PI * A * B * C / 3 - M_PI * A * B * C * C / (4 * R);
    assert_rel(t.m.volume_mm3, V, 1e-10, 0);
    /* depth x area would overstate it by 3C/(8R) */
    double naive = 2 * M_PI * A * B * C / 3;
    assert_rel(naive / t.m.volume_mm3 - 1, 3 * C / (8 * R) / (1 - 3 * C / (8 * R)), 1e-9, 0);
    /* the long axis runs along the limb (straight), the short one around it: the width
     * is the chord 2 R sin(B / R), shorter than the arc 2B */
    assert_true(sc.margin.angle_deg == 90 && A > B);
    assert_near(t.m.length_mm, 2 * A, 1e-9);
    assert_near(t.m.width_mm, 2 * R * sin(B / R), 1e-9);
    assert_true(t.m.projected_area_mm2 < t.m.area_mm2);
}

static void test_flat_crater_volume_closed_form(void **state)
{
    sim_scene sc;
    assert_int_equal(sim_scene_builtin("bowl-plane", &sc), 0);
    sc.profile.kind = SIM_PROFILE_CRATER;
    sc.profile.floor = 0.6;
    sc.profile.depth_mm = 9;
    sc.margin.angle_deg = 35;
    assert_ok(sim_scene_prepare(&sc, NULL, 0));
    double A = sc.margin.a_mm, B = sc.margin.b_mm, C = 9, f = 0.6;
    sim_truth t;
    assert_ok(sim_truth_compute(&sc, SIM_TRUTH_RES_DEFAULT, SIM_TRUTH_NUMERIC, &t));
    /* floor: C over rho < f; wall: C sqrt(1 - x^2), rho = f + (1 - f) x:
     * V = 2 pi A B C [f^2/2 + (1 - f)(f pi/4 + (1 - f)/3)] */
    double V = 2 * M_PI * A * B * C * (f * f / 2 + (1 - f) * (f * M_PI / 4 + (1 - f) / 3));
    assert_rel(t.m.volume_mm3, V, 1e-10, 0);
    assert_near(t.m.max_depth_mm, C, 1e-9);
    assert_near(t.m.length_mm, 2 * A, 1e-9);
}

static void test_halving_the_step_changes_each_metric_less_than_stated_error(void **state)
{
    for (int s = 0; s < sim_scene_builtin_count(); s++) {
        sim_scene sc;
        prepared(sim_scene_builtin_name(s), &sc);
        sim_truth a, b;
        assert_ok(sim_truth_compute(&sc, SIM_TRUTH_RES_DEFAULT, SIM_TRUTH_NUMERIC, &a));
        assert_ok(sim_truth_compute(&sc, 2 * SIM_TRUTH_RES_DEFAULT, SIM_TRUTH_NUMERIC, &b));
        for (int i = 0; i < SIM_NMETRICS; i++) {
            double va = sim_metric_get(&a.m, i), vb = sim_metric_get(&b.m, i), e = sim_metric_get(&a.err, i);
            if (!(fabs(va - vb) <= e)) {
                fail_msg("%s %s: %.12g at step h, %.12g at h/2: changed by %.3g, stated error %.3g",
                         sc.name, sim_metric_key(i), va, vb, fabs(va - vb), e);
            }
            assert_true(isfinite(va));
        }
        /* a wound has an area and a perimeter; the plane has none */
        if (sc.margin.kind != SIM_MARGIN_NONE) {
            assert_true(a.m.area_mm2 > 10 && a.m.perimeter_mm > 10 && a.m.width_mm > 1);
            assert_true(a.m.length_mm >= a.m.width_mm);
            assert_true(a.m.bed_area_mm2 > a.m.area_mm2 * 0.99);
            assert_rel(a.m.mean_depth_mm, a.m.volume_mm3 / a.m.area_mm2, 1e-12, 0);
        }
    }
}

static void test_raised_granulation_has_raised_volume(void **state)
{
    sim_scene sc;
    prepared("granulating", &sc);
    sim_truth t;
    assert_ok(sim_truth_compute(&sc, SIM_TRUTH_RES_DEFAULT, 0, &t));
    assert_true(sc.d.d_min < 0);
    assert_true(t.m.raised_volume_mm3 > 0.1);
    assert_true(t.m.volume_mm3 > 10 * t.m.raised_volume_mm3);
    /* without granulation, the same wound holds more and nothing is raised */
    sc.profile.granulation_mm = 0;
    assert_ok(sim_scene_prepare(&sc, NULL, 0));
    sim_truth u;
    assert_ok(sim_truth_compute(&sc, SIM_TRUTH_RES_DEFAULT, 0, &u));
    assert_near(u.m.raised_volume_mm3, 0, 1e-12);
    assert_true(u.m.volume_mm3 > t.m.volume_mm3);
}

static void test_max_depth_is_along_the_lid_normal_on_the_heel(void **state)
{
    sim_scene sc;
    prepared("heel-ulcer", &sc);
    sim_truth t;
    assert_ok(sim_truth_compute(&sc, SIM_TRUTH_RES_DEFAULT, 0, &t));
    /* the deepest bed point's normal-offset depth is the max depth, and it is the
     * distance from the bed to the lid (the torus of radius across): r - |X - axis| */
    double s, tt, h;
    assert_true(sim_local(&sc, t.deepest, &s, &tt, &h, NULL));
    assert_near(h, t.m.max_depth_mm, 1e-9);
    assert_near(t.m.max_depth_mm, sc.profile.depth_mm, 0.5);
    /* no sampled bed point is deeper */
    for (int i = 0; i < 20000; i++) {
        double a = (i * 0.61803398875 - floor(i * 0.61803398875)) * 2 * M_PI, r = sqrt((i + 0.5) / 20000.0) * sc.d.r_max;
        double D = sim_depth(&sc, r * cos(a), r * sin(a), NULL, NULL);
        assert_true(D <= t.m.max_depth_mm + 1e-9);
    }
}

static void test_outline_jitter_has_the_requested_rms(void **state)
{
    sim_scene sc;
    prepared("bowl-plane", &sc);
    enum { N = 400 };
    static double m[N][2], o[N][2], o2[N][2];
    sim_margin_px(&sc, N, m);
    sim_outline_px(&sc, 0.0, 3, N, o);
    for (int i = 0; i < N; i++) {
        assert_near(o[i][0], m[i][0], 1e-9);
        assert_near(o[i][1], m[i][1], 1e-9);
    }
    sim_outline_px(&sc, 0.5, 3, N, o);
    sim_outline_px(&sc, 0.5, 4, N, o2);
    /* facing the camera at 150 mm, 1 mm on the skin is 1400/150 px */
    double ss = 0, diff = 0;
    for (int i = 0; i < N; i++) {
        double dx = o[i][0] - m[i][0], dy = o[i][1] - m[i][1];
        ss += dx * dx + dy * dy;
        diff += fabs(o[i][0] - o2[i][0]);
    }
    double rms_mm = sqrt(ss / N) * 150.0 / 1400.0;
    assert_near(rms_mm, 0.5, 0.05);
    assert_true(diff > 1.0);
}

static void test_aim_and_body_axis_in_the_image(void **state)
{
    sim_scene sc;
    prepared("bowl-plane", &sc);
    double aim[2], ax[2];
    assert_ok(sim_aim_px(&sc, aim, ax));
    assert_near(aim[0], sc.rig.camera.cx, 1e-9);
    assert_near(aim[1], sc.rig.camera.cy, 1e-9);
    assert_near(ax[0], 0, 1e-9);
    assert_near(ax[1], -1, 1e-9);
    sc.pose.roll_deg = 90;
    assert_ok(sim_scene_prepare(&sc, NULL, 0));
    assert_ok(sim_aim_px(&sc, aim, ax));
    assert_near(hypot(ax[0], ax[1]), 1, 1e-12);
    assert_near(fabs(ax[0]), 1, 1e-6);
}

static void test_scene_without_wound_has_zero_metrics(void **state)
{
    sim_scene sc;
    prepared("plane", &sc);
    sim_truth t;
    assert_ok(sim_truth_compute(&sc, SIM_TRUTH_RES_DEFAULT, 0, &t));
    for (int i = 0; i < SIM_NMETRICS; i++) {
        assert_near(sim_metric_get(&t.m, i), 0, 0);
    }
    /* unprepared scenes and bad resolutions are refused */
    sim_scene raw;
    sim_scene_default(&raw);
    assert_int_equal(sim_truth_compute(&raw, 4, 0, &t), -1);
    assert_int_equal(sim_truth_compute(&sc, 0, 0, &t), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ellipse_perimeter_and_ellipsoid_area_formulas),
        cmocka_unit_test(test_bowl_plane_truth_equals_closed_forms),
        cmocka_unit_test(test_bowl_on_limb_volume_has_the_curvature_term),
        cmocka_unit_test(test_flat_crater_volume_closed_form),
        cmocka_unit_test(test_halving_the_step_changes_each_metric_less_than_stated_error),
        cmocka_unit_test(test_raised_granulation_has_raised_volume),
        cmocka_unit_test(test_max_depth_is_along_the_lid_normal_on_the_heel),
        cmocka_unit_test(test_outline_jitter_has_the_requested_rms),
        cmocka_unit_test(test_aim_and_body_axis_in_the_image),
        cmocka_unit_test(test_scene_without_wound_has_zero_metrics),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
