/* PDE wound templates (pdecore/template.h): an elliptic template's area and perimeter
 * against the ellipse's (k^2 pi/4 L W, Ramanujan's perimeter of the k-scaled ellipse), its
 * volume against an independent quadrature of the bed's depth over the projected area, the
 * figures' scaling in L, W, D, the limb's curvature tending to the plane, the roughness,
 * the sd's parts, the patches' round trip through the record layout, and bad input. */
#include "testkit.h"
#include "pdecore/model.h"
#include "pdecore/pdmath.h"
#include "pdecore/template.h"

#include <string.h>

static unsigned char g_work[16384] __attribute__((aligned(16)));
static pde_template g_t, g_u;

#if PDE_REAL_IS_FLOAT
#define REL 2e-4
#else
#define REL 1e-8
#endif

static pde_template_input input(double L, double W, double D, int margin, int bed)
{
    pde_template_input in;
    memset(&in, 0, sizeof in);
    in.length_mm = (pde_real)L;
    in.width_mm = (pde_real)W;
    in.depth_mm = (pde_real)D;
    in.margin = margin;
    in.bed = bed;
    return in;
}

static void build(const pde_template_input *in, pde_template *t)
{
    assert_true(pde_template_workspace_size() <= sizeof g_work);
    assert_ok(pde_template_build(in, NULL, g_work, sizeof g_work, t));
}

/* Ramanujan's second approximation of an ellipse's perimeter (relative error ~ h^5 / 2^17
 * with h = ((a - b) / (a + b))^2: under 1e-9 at b / a = 0.6) */
static double ellipse_perimeter(double a, double b)
{
    double h = (a - b) * (a - b) / ((a + b) * (a + b));
    return M_PI * (a + b) * (1 + 3 * h / (10 + sqrt(4 - 3 * h)));
}

static void test_elliptic_template_has_the_ellipse_area_and_perimeter(void **state)
{
    (void)state;
    const pde_template_table *tab = pde_template_table_fitted();
    assert_true(tab->train_wounds > 0);
    for (int bed = 0; bed < PDE_TEMPLATE_BEDS; bed++) {
        pde_template_input in = input(30, 18, 5, PDE_TEMPLATE_ELLIPSE, bed);
        build(&in, &g_t);
        double k2 = (double)tab->margin[0].k0, k = sqrt(k2);
        /* the lid is the plane patch inside the margin, a k-scaled ellipse */
        assert_rel(g_t.area_mm2, k2 * M_PI / 4 * 30 * 18, 1e-4, 1);
        /* the 256-gon of the ellipse: short of the perimeter by ~ (2 pi / 256)^2 / 24 */
        assert_rel(g_t.perimeter_mm, ellipse_perimeter(15 * k, 9 * k), 2e-4, 1);
        assert_true(g_t.volume_mm3 > 0);
        assert_true(g_t.closure < 1e-4);
        assert_true(g_t.bed_area_mm2 > g_t.area_mm2);
    }
}

/* the volume between the flat lid z = 0 and the bed, integrated over the bed patch's
 * parameters as the projected column height: V = int -z (x_u y_v - x_v y_u) du dv */
#ifdef TESTKIT_MINI
#define PV_NU 50 /* the emulated targets: fewer evaluations */
#define PV_NV 48
#define PV_TOL 1e-3 /* measured: 2.8e-4 at worst (the crater) */
#else
#define PV_NU 200
#define PV_NV 128
#define PV_TOL 2e-4
#endif
static double projected_volume(const pde_bw_patch *bed)
{
    const int nu = PV_NU, nv = PV_NV;
    double V = 0;
    for (int i = 0; i < nu; i++) {
        double u = (i + 0.5) / nu;
        for (int j = 0; j < nv; j++) {
            pde_bw_point p;
            int err = pde_bw_eval_grid(bed, (pde_real)u, j, nv, &p);
            assert_true(err == 0 || err == PDE_EDEGEN);
            double jac = (double)p.Xu[0] * (double)p.Xv[1] - (double)p.Xv[0] * (double)p.Xu[1];
            V += -(double)p.X[2] * jac;
        }
    }
    return fabs(V) * (1.0 / nu) * (2 * M_PI / nv);
}

static void test_volume_agrees_with_the_projected_depth_integral(void **state)
{
    (void)state;
    for (int bed = 0; bed < PDE_TEMPLATE_BEDS; bed++) {
        pde_template_input in = input(26, 20, bed == PDE_TEMPLATE_ABRASION ? 0.8 : 6,
                                      PDE_TEMPLATE_IRREGULAR, bed);
        in.roughness = (pde_real)0.1;
        build(&in, &g_t);
        /* midpoint rule in u (second order), trapezoid in v */
        assert_rel(g_t.volume_mm3, projected_volume(&g_t.bed), PV_TOL, 1);
    }
}

static void test_figures_scale_with_length_width_and_depth(void **state)
{
    (void)state;
    pde_template_input in = input(24, 15, 4, PDE_TEMPLATE_IRREGULAR, PDE_TEMPLATE_SLOPE);
    in.roughness = (pde_real)0.15;
    build(&in, &g_t);
    in.length_mm *= 2;
    in.width_mm *= 2;
    in.depth_mm *= 2;
    build(&in, &g_u);
    assert_rel(g_u.area_mm2, 4 * (double)g_t.area_mm2, REL * 10, 1);
    assert_rel(g_u.volume_mm3, 8 * (double)g_t.volume_mm3, REL * 10, 1);
    assert_rel(g_u.perimeter_mm, 2 * (double)g_t.perimeter_mm, REL * 10, 1);
    /* depth alone scales the volume, not the area of the lid */
    in = input(24, 15, 8, PDE_TEMPLATE_IRREGULAR, PDE_TEMPLATE_SLOPE);
    in.roughness = (pde_real)0.15;
    build(&in, &g_u);
    assert_rel(g_u.area_mm2, g_t.area_mm2, REL * 10, 1);
    assert_rel(g_u.volume_mm3, 2 * (double)g_t.volume_mm3, REL * 10, 1);
}

static void test_a_wide_limb_tends_to_the_plane_and_a_narrow_one_differs(void **state)
{
    (void)state;
    pde_template_input in = input(30, 20, 5, PDE_TEMPLATE_ELLIPSE, PDE_TEMPLATE_BOWL);
    build(&in, &g_t);
    in.limb_radius_mm = 1000;
    build(&in, &g_u);
    assert_rel(g_u.area_mm2, g_t.area_mm2, 1e-3, 1);
    assert_rel(g_u.volume_mm3, g_t.volume_mm3, 2e-3, 1);
    in.limb_radius_mm = 30;
    build(&in, &g_u);
    /* the chord W across a 30 mm limb is an arc of 2 R asin(W / 2R): a larger lid */
    assert_true(g_u.area_mm2 > g_t.area_mm2 * (pde_real)1.01);
    /* the lid is the skin: its points lie on the cylinder y^2 + (z + R)^2 = R^2 */
    for (int j = 0; j < 16; j++) {
        pde_bw_point p;
        assert_ok(pde_bw_eval_grid(&g_u.lid, (pde_real)0.5, j, 16, &p));
        double r = hypot((double)p.X[1], (double)p.X[2] + 30);
        assert_near(r, 30, 0.05);
    }
}

static void test_roughness_lengthens_the_margin_and_moves_the_area(void **state)
{
    (void)state;
    const pde_template_table *tab = pde_template_table_fitted();
    pde_template_input in = input(30, 20, 5, PDE_TEMPLATE_IRREGULAR, PDE_TEMPLATE_BOWL);
    build(&in, &g_t);
    in.roughness = (pde_real)0.3;
    build(&in, &g_u);
    assert_true(g_u.perimeter_mm > g_t.perimeter_mm * (pde_real)1.02);
    in.roughness = (pde_real)0.15;
    build(&in, &g_u);
    /* the area follows k^2 = k0 + k1 r times the mean of exp(2 e r g(v)) over the margin,
     * g the header's pattern (harmonics 2..7, 1/j, phase 1.3 j, unit RMS): the exact area
     * of the margin curve; the patch holds its modes <= 8 */
    double er = (double)tab->margin[1].e * 0.15, ss = 0, mean = 0;
    for (int j = 2; j <= 7; j++) {
        ss += 0.5 / (j * j);
    }
    for (int q = 0; q < 4096; q++) {
        double v = 2 * M_PI * q / 4096, g = 0;
        for (int j = 2; j <= 7; j++) {
            g += cos(j * v + 1.3 * j) / j;
        }
        mean += exp(2 * er * g / sqrt(ss)) / 4096;
    }
    double k2r = ((double)tab->margin[1].k0 + 0.15 * (double)tab->margin[1].k1) / (double)tab->margin[1].k0;
    assert_rel(g_u.area_mm2, (double)g_t.area_mm2 * k2r * mean, 0.004, 1);
}

static void test_sd_is_the_library_scatter_with_the_ruler_in_quadrature(void **state)
{
    (void)state;
    const pde_template_table *tab = pde_template_table_fitted();
    pde_template_input in = input(30, 20, 5, PDE_TEMPLATE_IRREGULAR, PDE_TEMPLATE_CRATER);
    in.roughness = (pde_real)0.1;
    build(&in, &g_t);
    assert_rel(g_t.area_sd_mm2, (double)tab->margin[1].sd_area * (double)g_t.area_mm2, REL * 10, 1e-6);
    assert_rel(g_t.volume_sd_mm3, (double)tab->sd_volume[1][1] * (double)g_t.volume_mm3, REL * 10, 1e-6);
    assert_rel(g_t.perimeter_sd_mm, (double)tab->margin[1].sd_perimeter * (double)g_t.perimeter_mm,
               REL * 10, 1e-6);
    in.ruler_sd_mm = 1;
    build(&in, &g_u);
    double sa = (double)tab->margin[1].sd_area, sv = (double)tab->sd_volume[1][1];
    double rl = 1.0 / 900 + 1.0 / 400, rd = 1.0 / 25;
    assert_rel(g_u.area_sd_mm2, (double)g_u.area_mm2 * sqrt(sa * sa + rl), REL * 10, 1e-6);
    assert_rel(g_u.volume_sd_mm3, (double)g_u.volume_mm3 * sqrt(sv * sv + rl + rd), REL * 10, 1e-6);
    assert_rel(g_u.area_mm2, g_t.area_mm2, REL, 1); /* the ruler changes the sd only */
}

static void test_patches_round_trip_through_the_record_layout(void **state)
{
    (void)state;
    pde_template_input in = input(22, 16, 3, PDE_TEMPLATE_IRREGULAR, PDE_TEMPLATE_ABRASION);
    in.roughness = (pde_real)0.2;
    build(&in, &g_t);
    static pde_real coef[PDE_MODEL_COEFS(PDE_TEMPLATE_N)];
    assert_ok(pde_model_patch_export(&g_t.bed, coef, PDE_MODEL_COEFS(PDE_TEMPLATE_N)));
    pde_bw_patch p;
    assert_ok(pde_model_patch_import(&p, g_t.bed.a, g_t.bed.N, coef));
    for (int j = 0; j < 12; j++) {
        pde_bw_point a, b;
        int ea = pde_bw_eval_grid(&g_t.bed, (pde_real)(j / 12.0), j, 12, &a);
        int eb = pde_bw_eval_grid(&p, (pde_real)(j / 12.0), j, 12, &b);
        assert_true((ea == 0 || ea == PDE_EDEGEN) && (eb == 0 || eb == PDE_EDEGEN));
        for (int c = 0; c < 3; c++) {
            assert_near(b.X[c], a.X[c], 1e-4);
        }
    }
    /* the bed reaches D at u = 1 */
    pde_bw_point e;
    int err = pde_bw_eval(&g_t.bed, 1, 0, &e);
    assert_true(err == 0 || err == PDE_EDEGEN);
    assert_near(e.X[2], -3, 1e-4);
}

static void test_bad_inputs_get_their_codes(void **state)
{
    (void)state;
    pde_template_input in = input(30, 20, 5, PDE_TEMPLATE_ELLIPSE, PDE_TEMPLATE_BOWL);
    memset(&g_u, 0x5a, sizeof g_u);
    pde_template keep = g_u;
    pde_template_input bad = in;
    bad.width_mm = 31; /* W > L */
    assert_int_equal(pde_template_build(&bad, NULL, g_work, sizeof g_work, &g_u), PDE_EINVAL);
    bad = in;
    bad.depth_mm = pde_nan();
    assert_int_equal(pde_template_build(&bad, NULL, g_work, sizeof g_work, &g_u), PDE_EDOM);
    bad = in;
    bad.length_mm = pde_inf();
    assert_int_equal(pde_template_check(&bad), PDE_EDOM);
    bad = in;
    bad.roughness = (pde_real)0.1; /* roughness on an ellipse */
    assert_int_equal(pde_template_check(&bad), PDE_EINVAL);
    bad = in;
    bad.margin = 2;
    assert_int_equal(pde_template_check(&bad), PDE_EINVAL);
    bad = in;
    bad.bed = -1;
    assert_int_equal(pde_template_check(&bad), PDE_EINVAL);
    bad = in;
    bad.limb_radius_mm = 5; /* below 10 mm */
    assert_int_equal(pde_template_check(&bad), PDE_EINVAL);
    bad = in;
    bad.limb_radius_mm = 12;
    bad.width_mm = 25; /* W > 2R */
    assert_int_equal(pde_template_check(&bad), PDE_EINVAL);
    bad = in;
    bad.limb_radius_mm = 12;
    bad.width_mm = 20;
    bad.depth_mm = 12; /* D >= R */
    assert_int_equal(pde_template_check(&bad), PDE_EINVAL);
    bad = in;
    bad.depth_mm = (pde_real)0.01;
    assert_int_equal(pde_template_check(&bad), PDE_EINVAL);
    bad = in;
    bad.ruler_sd_mm = -1;
    assert_int_equal(pde_template_check(&bad), PDE_EINVAL);
    assert_int_equal(pde_template_check(NULL), PDE_EINVAL);
    assert_int_equal(pde_template_build(&in, NULL, g_work, pde_template_workspace_size() - 1, &g_u),
                     PDE_ENOSPC);
    assert_int_equal(pde_template_build(&in, NULL, NULL, sizeof g_work, &g_u), PDE_EINVAL);
    assert_int_equal(pde_template_build(&in, NULL, g_work, sizeof g_work, NULL), PDE_EINVAL);
    assert_memory_equal(&g_u, &keep, sizeof g_u);
    assert_ok(pde_template_check(&in));
    assert_string_equal(pde_template_bed_name(PDE_TEMPLATE_SLOPE), "slope");
    assert_string_equal(pde_template_margin_name(PDE_TEMPLATE_IRREGULAR), "irregular");
    assert_null(pde_template_bed_name(4));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_elliptic_template_has_the_ellipse_area_and_perimeter),
        cmocka_unit_test(test_volume_agrees_with_the_projected_depth_integral),
        cmocka_unit_test(test_figures_scale_with_length_width_and_depth),
        cmocka_unit_test(test_a_wide_limb_tends_to_the_plane_and_a_narrow_one_differs),
        cmocka_unit_test(test_roughness_lengthens_the_margin_and_moves_the_area),
        cmocka_unit_test(test_sd_is_the_library_scatter_with_the_ruler_in_quadrature),
        cmocka_unit_test(test_patches_round_trip_through_the_record_layout),
        cmocka_unit_test(test_bad_inputs_get_their_codes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
