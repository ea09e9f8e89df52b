/* host-sim's template library (sim/library.h): every class draws prepared wounds of its
 * kind within the stated ranges, the same index gives the same wound, the training and
 * test sets differ, and the truth of a library ellipse bowl in a plane is its closed
 * form. */
#include "testkit.h"

#include <string.h>

#include "sim/library.h"
#include "sim/truth.h"

static void test_every_class_draws_its_kind_within_the_ranges(void **state)
{
    (void)state;
    for (int m = 0; m < SIM_LIB_MARGINS; m++) {
        for (int b = 0; b < SIM_LIB_BEDS; b++) {
            int limbs = 0;
            for (int i = 0; i < 12; i++) {
                sim_scene sc;
                sim_lib_wound w;
                assert_int_equal(sim_lib_scene(SIM_LIB_TRAIN, m, b, i, &sc, &w), 0);
                assert_true(sc.d.prepared);
                assert_int_equal(w.margin, m);
                assert_int_equal(w.bed, b);
                assert_int_equal(sc.margin.kind, m == 0 ? SIM_MARGIN_ELLIPSE : SIM_MARGIN_IRREGULAR);
                if (m == 0) {
                    assert_true(w.roughness == 0);
                } else {
                    assert_true(w.roughness >= 0.04 && w.roughness <= 0.20);
                    assert_true(sc.margin.irregularity == w.roughness);
                }
                assert_true(sc.margin.a_mm >= 6 && sc.margin.a_mm <= 25);
                assert_true(sc.margin.b_mm <= sc.margin.a_mm && sc.margin.b_mm >= 0.5 * sc.margin.a_mm);
                const sim_profile *p = &sc.profile;
                switch (b) {
                case 0:
                    assert_int_equal(p->kind, SIM_PROFILE_BOWL);
                    break;
                case 1:
                    assert_int_equal(p->kind, SIM_PROFILE_CRATER);
                    assert_true(p->floor >= 0.3 && p->floor <= 0.7);
                    break;
                case 2:
                    assert_int_equal(p->kind, SIM_PROFILE_CRATER);
                    assert_true(p->depth_mm >= 0.3 && p->depth_mm <= 1.5);
                    break;
                default:
                    assert_int_equal(p->kind, SIM_PROFILE_SLOPE);
                    assert_true(p->slope >= 0.2 && p->slope <= 0.8);
                }
                assert_true(p->granulation_mm == 0);
                if (sc.surface.kind == SIM_SURFACE_CYLINDER) {
                    limbs++;
                    assert_true(w.limb_radius_mm == sc.surface.radius_mm);
                } else {
                    assert_int_equal(sc.surface.kind, SIM_SURFACE_PLANE);
                    assert_true(w.limb_radius_mm == 0);
                }
            }
            assert_true(limbs >= 1 && limbs <= 9); /* one in three, loosely */
        }
    }
    assert_string_equal(sim_lib_bed_name(2), "abrasion");
    assert_string_equal(sim_lib_margin_name(1), "irregular");
    sim_scene sc;
    assert_int_equal(sim_lib_scene(SIM_LIB_TRAIN, 2, 0, 0, &sc, NULL), -1);
    assert_int_equal(sim_lib_scene(SIM_LIB_TEST, 0, 4, 0, &sc, NULL), -1);
    assert_int_equal(sim_lib_scene(SIM_LIB_TEST, 0, 0, -1, &sc, NULL), -1);
}

static void test_draws_repeat_and_the_sets_differ(void **state)
{
    (void)state;
    for (int i = 0; i < 8; i++) {
        sim_scene a, b, c;
        assert_int_equal(sim_lib_scene(SIM_LIB_TRAIN, 1, 3, i, &a, NULL), 0);
        assert_int_equal(sim_lib_scene(SIM_LIB_TRAIN, 1, 3, i, &b, NULL), 0);
        assert_int_equal(sim_lib_scene(SIM_LIB_TEST, 1, 3, i, &c, NULL), 0);
        assert_true(a.margin.a_mm == b.margin.a_mm && a.profile.depth_mm == b.profile.depth_mm &&
                    a.seed == b.seed);
        assert_string_equal(a.name, b.name);
        assert_true(a.seed != c.seed && a.margin.a_mm != c.margin.a_mm);
        assert_true(strcmp(a.name, c.name) != 0);
        for (int j = 0; j < i; j++) { /* and the wounds within a set differ */
            sim_scene d;
            assert_int_equal(sim_lib_scene(SIM_LIB_TRAIN, 1, 3, j, &d, NULL), 0);
            assert_true(d.margin.a_mm != a.margin.a_mm);
        }
    }
}

static void test_truth_of_a_plane_ellipse_bowl_is_its_closed_form(void **state)
{
    (void)state;
    for (int i = 0; i < 12; i++) {
        sim_scene sc;
        sim_lib_wound w;
        sim_truth t;
        assert_int_equal(sim_lib_truth(SIM_LIB_TEST, 0, 0, i, 2, &sc, &w, &t), 0);
        if (sc.surface.kind != SIM_SURFACE_PLANE) {
            continue;
        }
        double A = sc.margin.a_mm, B = sc.margin.b_mm, C = sc.profile.depth_mm;
        assert_rel(t.m.area_mm2, M_PI * A * B, 1e-9, 1);
        assert_rel(t.m.volume_mm3, 2 * M_PI * A * B * C / 3, 1e-9, 1);
        assert_rel(t.m.length_mm, 2 * A, 1e-3, 1);
        assert_rel(t.m.width_mm, 2 * B, 1e-3, 1);
        pde_template_input in;
        sim_lib_template_input(&w, &t, &in);
        assert_true(in.length_mm == t.m.length_mm && in.depth_mm == t.m.max_depth_mm);
        assert_int_equal(in.margin, 0);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_class_draws_its_kind_within_the_ranges),
        cmocka_unit_test(test_draws_repeat_and_the_sets_differ),
        cmocka_unit_test(test_truth_of_a_plane_ellipse_bowl_is_its_closed_form),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
