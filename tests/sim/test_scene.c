/*
 * Scenes: the built-ins are valid, every out-of-range parameter is refused with a
 * message naming it, scene files round-trip and bad ones are refused by key, and the
 * geometry is self-consistent (normal-offset coordinates invert the lid, analytic
 * derivatives match finite differences).
 */
#include "testkit.h"

#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "sim/rng.h"
#include "sim/scene.h"

static void test_builtin_scenes_are_valid_and_named(void **state)
{
    const char *need[] = {"plane", "bowl-plane", "limb-ulcer", "heel-ulcer", "shallow-abrasion", "deep-crater"};
    for (size_t i = 0; i < sizeof need / sizeof need[0]; i++) {
        sim_scene sc;
        assert_int_equal(sim_scene_builtin(need[i], &sc), 0);
        assert_string_equal(sc.name, need[i]);
    }
    for (int i = 0; i < sim_scene_builtin_count(); i++) {
        sim_scene sc;
        char err[256] = "";
        assert_int_equal(sim_scene_builtin(sim_scene_builtin_name(i), &sc), 0);
        if (sim_scene_prepare(&sc, err, sizeof err) != 0) {
            fail_msg("%s: %s", sc.name, err);
        }
        assert_non_null(sim_scene_builtin_summary(i));
    }
    sim_scene sc;
    assert_int_equal(sim_scene_builtin("no-such-scene", &sc), -1);
    /* the depths and surfaces the brief asks for */
    assert_int_equal(sim_scene_builtin("shallow-abrasion", &sc), 0);
    assert_near(sc.profile.depth_mm, 0.5, 0);
    assert_int_equal(sim_scene_builtin("deep-crater", &sc), 0);
    assert_near(sc.profile.depth_mm, 15, 0);
    assert_int_equal(sim_scene_builtin("limb-ulcer", &sc), 0);
    assert_in_range((long)sc.surface.radius_mm, 40, 60);
}

typedef struct bad_case {
    const char *key;
    void (*spoil)(sim_scene *sc);
} bad_case;

static void s_radius(sim_scene *sc) { sc->surface.kind = SIM_SURFACE_CYLINDER; sc->surface.radius_mm = 10; }
static void s_along(sim_scene *sc) { sc->surface.kind = SIM_SURFACE_HEEL; sc->surface.along_mm = 20; }
static void s_a(sim_scene *sc) { sc->margin.a_mm = -1; }
static void s_b(sim_scene *sc) { sc->margin.b_mm = NAN; }
static void s_harm(sim_scene *sc) { sc->margin.kind = SIM_MARGIN_IRREGULAR; sc->margin.harmonics = 1; }
static void s_irr(sim_scene *sc) { sc->margin.kind = SIM_MARGIN_IRREGULAR; sc->margin.irregularity = 0.9; }
static void s_depth(sim_scene *sc) { sc->profile.depth_mm = 0; }
static void s_floor(sim_scene *sc) { sc->profile.floor = 1.0; }
static void s_gran(sim_scene *sc) { sc->profile.granulation_mm = -0.1; }
static void s_dist(sim_scene *sc) { sc->pose.distance_mm = 10; }
static void s_tilt(sim_scene *sc) { sc->pose.tilt_x_deg = 89; }
static void s_bits(sim_scene *sc) { sc->sensor.bit_depth = 17; }
static void s_black(sim_scene *sc) { sc->sensor.black_level = 1024; }
static void s_fx(sim_scene *sc) { sc->rig.camera.fx = -3; }
static void s_dist5(sim_scene *sc) { sc->rig.projector.dist[2] = 12; }
static void s_rot(sim_scene *sc) { sc->rig.R[0] = 2; }
static void s_fit(sim_scene *sc) { sc->surface.kind = SIM_SURFACE_CYLINDER; sc->surface.radius_mm = 20; sc->margin.a_mm = 40; }
static void s_deep(sim_scene *sc) { sc->surface.kind = SIM_SURFACE_CYLINDER; sc->surface.radius_mm = 40; sc->profile.depth_mm = 30; }

static void test_out_of_range_parameters_are_refused_by_name(void **state)
{
    const bad_case cases[] = {
        {"surface.radius_mm", s_radius}, {"surface.along_mm", s_along}, {"margin.a_mm", s_a},
        {"margin.b_mm", s_b}, {"margin.harmonics", s_harm}, {"margin.irregularity", s_irr},
        {"profile.depth_mm", s_depth}, {"profile.floor", s_floor}, {"profile.granulation_mm", s_gran},
        {"pose.distance_mm", s_dist}, {"pose.tilt_x_deg", s_tilt}, {"sensor.bit_depth", s_bits},
        {"sensor.black_level", s_black}, {"calibration.camera.fx", s_fx},
        {"calibration.projector.dist", s_dist5}, {"calibration.projector_from_camera", s_rot},
        {"does not fit", s_fit}, {"profile.depth_mm", s_deep},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        sim_scene sc;
        sim_scene_builtin("bowl-plane", &sc);
        cases[i].spoil(&sc);
        char err[256] = "";
        if (sim_scene_prepare(&sc, err, sizeof err) == 0) {
            fail_msg("case %s: accepted, expected a refusal", cases[i].key);
        }
        if (strstr(err, cases[i].key) == NULL) {
            fail_msg("case %s: message '%s' does not name it", cases[i].key, err);
        }
    }
}

static void test_scene_json_round_trip(void **state)
{
    for (int i = 0; i < sim_scene_builtin_count(); i++) {
        sim_scene a, b;
        sim_scene_builtin(sim_scene_builtin_name(i), &a);
        a.seed = 1234567;
        a.pose.tilt_x_deg = 12.5;
        a.rig.camera.dist[0] = -0.01;
        char *js = sim_scene_to_json(&a);
        assert_non_null(js);
        sim_scene_default(&b);
        char err[256];
        if (sim_scene_from_json(&b, js, err, sizeof err) != 0) {
            fail_msg("%s: %s", a.name, err);
        }
        free(js);
        assert_string_equal(a.name, b.name);
        assert_true(a.seed == b.seed);
        assert_int_equal(a.surface.kind, b.surface.kind);
        assert_int_equal(a.margin.kind, b.margin.kind);
        assert_int_equal(a.profile.kind, b.profile.kind);
        assert_near(a.margin.a_mm, b.margin.a_mm, 0);
        assert_near(a.profile.granulation_mm, b.profile.granulation_mm, 0);
        assert_near(a.pose.tilt_x_deg, b.pose.tilt_x_deg, 0);
        assert_near(a.rig.camera.dist[0], b.rig.camera.dist[0], 0);
        assert_memory_equal(a.rig.R, b.rig.R, sizeof a.rig.R);
    }
    /* a capture's sidecar holds its scene */
    sim_scene a, b;
    sim_scene_builtin("heel-ulcer", &a);
    char *js = sim_scene_to_json(&a);
    char wrapped[16384];
    snprintf(wrapped, sizeof wrapped, "{\"format\": \"woundsim-truth\", \"version\": 1, \"optics\": {}, \"scene\": %s}", js);
    free(js);
    sim_scene_default(&b);
    assert_ok(sim_scene_from_json(&b, wrapped, NULL, 0));
    assert_int_equal(b.surface.kind, SIM_SURFACE_HEEL);
    assert_string_equal(b.name, "heel-ulcer");
}

static void test_bad_scene_json_is_refused_by_key(void **state)
{
    const struct { const char *json, *needle; } cases[] = {
        {"{", "not valid JSON"},
        {"[1, 2]", "must be a JSON object"},
        {"{\"colour\": 1}", "colour: unknown key"},
        {"{\"builtin\": \"nope\"}", "builtin"},
        {"{\"surface\": {\"kind\": \"sphere\"}}", "surface.kind"},
        {"{\"surface\": {\"radius\": 50}}", "surface.radius: unknown key"},
        {"{\"margin\": {\"a_mm\": \"ten\"}}", "margin.a_mm"},
        {"{\"margin\": {\"harmonics\": 2.5}}", "margin.harmonics"},
        {"{\"profile\": 3}", "profile: must be an object"},
        {"{\"pose\": {\"offset_mm\": [1]}}", "pose.offset_mm"},
        {"{\"seed\": -1}", "seed"},
        {"{\"calibration\": {\"camera\": {\"dist\": [0, 0, 0]}}}", "calibration.camera.dist"},
        {"{\"calibration\": {\"projector_from_camera\": {\"t\": [1, 2, \"x\"]}}}", "projector_from_camera.t"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        sim_scene sc;
        sim_scene_default(&sc);
        char err[256] = "";
        if (sim_scene_from_json(&sc, cases[i].json, err, sizeof err) == 0) {
            fail_msg("'%s' accepted", cases[i].json);
        }
        if (strstr(err, cases[i].needle) == NULL) {
            fail_msg("'%s': message '%s' lacks '%s'", cases[i].json, err, cases[i].needle);
        }
    }
    /* a file: unreadable, and one that names its path in the message */
    sim_scene sc;
    char err[512] = "";
    assert_int_equal(sim_scene_load("/nonexistent/scene.json", &sc, err, sizeof err), -1);
    assert_non_null(strstr(err, "/nonexistent/scene.json"));
    char path[] = "/tmp/woundsim-scene-XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    const char *text = "{\"builtin\": \"bowl-plane\", \"profile\": {\"depth_mm\": 4, \"wobble\": 1}}";
    assert_true(write(fd, text, strlen(text)) == (ssize_t)strlen(text));
    close(fd);
    assert_int_equal(sim_scene_load(path, &sc, err, sizeof err), -1);
    assert_non_null(strstr(err, path));
    assert_non_null(strstr(err, "profile.wobble"));
    unlink(path);
}

static void test_normal_offset_coordinates_invert_the_lid(void **state)
{
    const char *names[] = {"bowl-plane", "limb-ulcer", "heel-ulcer"};
    sim_rng r;
    sim_rng_seed(&r, 42);
    for (int k = 0; k < 3; k++) {
        sim_scene sc;
        sim_scene_builtin(names[k], &sc);
        assert_ok(sim_scene_prepare(&sc, NULL, 0));
        for (int i = 0; i < 2000; i++) {
            double s = (sim_rng_uniform(&r) - 0.5) * 40, t = (sim_rng_uniform(&r) - 0.5) * 40;
            double h = (sim_rng_uniform(&r) - 0.3) * 10;
            sim_lid L;
            sim_lid_eval(&sc, s, t, &L);
            double X[3], s2, t2, h2, g[9];
            for (int a = 0; a < 3; a++) {
                X[a] = L.P[a] - h * L.N[a];
            }
            assert_true(sim_local(&sc, X, &s2, &t2, &h2, g));
            assert_near(s2, s, 1e-9);
            assert_near(t2, t, 1e-9);
            assert_near(h2, h, 1e-9);
            /* N is a unit normal, orthogonal to the tangents; grad h = -N on the lid */
            assert_near(L.N[0] * L.N[0] + L.N[1] * L.N[1] + L.N[2] * L.N[2], 1, 1e-12);
            assert_near(L.N[0] * L.Ps[0] + L.N[1] * L.Ps[1] + L.N[2] * L.Ps[2], 0, 1e-12);
            assert_near(L.N[0] * L.Pt[0] + L.N[1] * L.Pt[1] + L.N[2] * L.Pt[2], 0, 1e-12);
            /* derivatives by central differences */
            const double e = 1e-5;
            sim_lid Lp, Lm;
            sim_lid_eval(&sc, s + e, t, &Lp);
            sim_lid_eval(&sc, s - e, t, &Lm);
            for (int a = 0; a < 3; a++) {
                assert_near((Lp.P[a] - Lm.P[a]) / (2 * e), L.Ps[a], 1e-8);
                assert_near((Lp.N[a] - Lm.N[a]) / (2 * e), L.Ns[a], 1e-8);
            }
            sim_lid_eval(&sc, s, t + e, &Lp);
            sim_lid_eval(&sc, s, t - e, &Lm);
            for (int a = 0; a < 3; a++) {
                assert_near((Lp.P[a] - Lm.P[a]) / (2 * e), L.Pt[a], 1e-8);
                assert_near((Lp.N[a] - Lm.N[a]) / (2 * e), L.Nt[a], 1e-8);
            }
            /* gradients of the coordinates */
            for (int a = 0; a < 3; a++) {
                double Xp[3] = {X[0], X[1], X[2]}, Xm[3] = {X[0], X[1], X[2]}, sp, tp, hp, sm, tm, hm;
                Xp[a] += e;
                Xm[a] -= e;
                sim_local(&sc, Xp, &sp, &tp, &hp, NULL);
                sim_local(&sc, Xm, &sm, &tm, &hm, NULL);
                assert_near((sp - sm) / (2 * e), g[a], 1e-6);
                assert_near((tp - tm) / (2 * e), g[3 + a], 1e-6);
                assert_near((hp - hm) / (2 * e), g[6 + a], 1e-6);
            }
            /* the area element and curvatures */
            double cx = L.Ps[1] * L.Pt[2] - L.Ps[2] * L.Pt[1], cy = L.Ps[2] * L.Pt[0] - L.Ps[0] * L.Pt[2],
                   cz = L.Ps[0] * L.Pt[1] - L.Ps[1] * L.Pt[0];
            assert_near(sqrt(cx * cx + cy * cy + cz * cz), L.J, 1e-12);
        }
    }
}

static void test_depth_gradient_matches_finite_differences(void **state)
{
    const char *names[] = {"bowl-plane", "limb-ulcer", "heel-ulcer", "shallow-abrasion", "granulating"};
    for (int k = 0; k < 5; k++) {
        sim_scene sc;
        sim_scene_builtin(names[k], &sc);
        assert_ok(sim_scene_prepare(&sc, NULL, 0));
        long n = 0;
        for (int i = 0; i < 3000; i++) {
            double a = i * 2.399963, r = sqrt((i + 0.5) / 3000.0) * sc.d.r_max;
            double s = r * cos(a), t = r * sin(a), g[2], rho;
            double D = sim_depth(&sc, s, t, g, &rho);
            if (rho > 0.97) {
                assert_near(D, 0, rho >= 1 ? 0 : 1e9);
                continue; /* the wall's square root is too steep for differences */
            }
            const double e = 1e-6;
            double ds = (sim_depth(&sc, s + e, t, NULL, NULL) - sim_depth(&sc, s - e, t, NULL, NULL)) / (2 * e);
            double dt = (sim_depth(&sc, s, t + e, NULL, NULL) - sim_depth(&sc, s, t - e, NULL, NULL)) / (2 * e);
            assert_near(g[0], ds, 1e-5 * (1 + fabs(ds)));
            assert_near(g[1], dt, 1e-5 * (1 + fabs(dt)));
            assert_true(D >= sc.d.d_min && D <= sc.d.d_max);
            n++;
        }
        assert_true(n > 1000);
    }
}

static void test_margin_radius_derivative_and_bounds(void **state)
{
    sim_scene sc;
    sim_scene_builtin("shallow-abrasion", &sc);
    assert_ok(sim_scene_prepare(&sc, NULL, 0));
    for (int i = 0; i < 1000; i++) {
        double phi = i * 2 * M_PI / 1000, r, dr, rp, rm, d;
        sim_margin_radius(&sc, phi, &r, &dr);
        sim_margin_radius(&sc, phi + 1e-6, &rp, &d);
        sim_margin_radius(&sc, phi - 1e-6, &rm, &d);
        assert_near(dr, (rp - rm) / 2e-6, 1e-5);
        assert_true(r <= sc.d.r_max && r >= sc.d.r_min);
        /* on the margin rho = 1 and D = 0; just inside the bed is below the lid */
        double rho;
        assert_near(sim_depth(&sc, 0.999 * r * cos(phi), 0.999 * r * sin(phi), NULL, &rho) > 0, 1, 0);
        assert_near(rho, 0.999, 1e-9);
    }
    /* the same seed gives the same margin, another seed another */
    sim_scene s2 = sc;
    s2.seed = sc.seed + 1;
    assert_ok(sim_scene_prepare(&s2, NULL, 0));
    double r1, r2, d;
    sim_margin_radius(&sc, 1.0, &r1, &d);
    sim_margin_radius(&s2, 1.0, &r2, &d);
    assert_true(fabs(r1 - r2) > 1e-3);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_builtin_scenes_are_valid_and_named),
        cmocka_unit_test(test_out_of_range_parameters_are_refused_by_name),
        cmocka_unit_test(test_scene_json_round_trip),
        cmocka_unit_test(test_bad_scene_json_is_refused_by_key),
        cmocka_unit_test(test_normal_offset_coordinates_invert_the_lid),
        cmocka_unit_test(test_depth_gradient_matches_finite_differences),
        cmocka_unit_test(test_margin_radius_derivative_and_bounds),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
