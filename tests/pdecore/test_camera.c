/* The lens model: OpenCV's projectPoints formula, its Jacobian, the iterative
 * undistortion's stated accuracy, and the checks of lenses and rigs. */
#include <string.h>
#include "testkit.h"
#include "pdecore/camera.h"
#include "pdecore/pdmath.h"

#if defined(PDE_REAL_FLOAT)
#define PX_TOL 2e-3   /* 5e-7 normalised at f = 1400, plus rounding */
#define REL 2e-6
#else
#define PX_TOL 1e-9
#define REL 1e-12
#endif

static pde_lens lens_with(const double d[5])
{
    pde_lens l;
    l.width = 1280;
    l.height = 800;
    l.fx = PDE_R(1400);
    l.fy = PDE_R(1390);
    l.cx = PDE_R(641.2);
    l.cy = PDE_R(398.7);
    for (int i = 0; i < 5; i++) {
        l.dist[i] = (pde_real)d[i];
    }
    return l;
}

/* the capture format's formula, written out here */
static void opencv(const double d[5], double x, double y, double *xd, double *yd)
{
    double r2 = x * x + y * y;
    double k = 1 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2;
    *xd = x * k + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x);
    *yd = y * k + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y;
}

static const double lenses[][5] = {
    {0, 0, 0, 0, 0},
    {-0.12, 0.08, 0.0008, -0.0005, -0.01},
    {0.06, -0.04, -0.0006, 0.0004, 0.005},
    {-0.3, 0.12, 0.002, 0.001, -0.02}, /* strong barrel */
};

static double lcg(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return (double)(*s >> 8) / 16777216.0;
}

static void test_distortion_is_the_opencv_formula_with_its_jacobian(void **state)
{
    uint32_t s = 3;
    for (int l = 0; l < 4; l++) {
        pde_lens lens = lens_with(lenses[l]);
        assert_true(pde_lens_is_pinhole(&lens) == (l == 0));
        for (int n = 0; n < 2000; n++) {
            double x = (lcg(&s) - 0.5) * 1.0, y = (lcg(&s) - 0.5) * 0.6;
            double wx, wy;
            opencv(lenses[l], (double)(pde_real)x, (double)(pde_real)y, &wx, &wy);
            pde_real xd, yd, xd2, yd2, J[4];
            pde_lens_distort(&lens, (pde_real)x, (pde_real)y, &xd, &yd);
            pde_lens_distort_jac(&lens, (pde_real)x, (pde_real)y, &xd2, &yd2, J);
            assert_rel(xd, wx, 8 * REL, 1e-3);
            assert_rel(yd, wy, 8 * REL, 1e-3);
            assert_true(xd == xd2 && yd == yd2);
            /* central differences in double */
            const double h = 1e-6;
            double ax, ay, bx, by, cx, cy, ex, ey;
            opencv(lenses[l], x + h, y, &ax, &ay);
            opencv(lenses[l], x - h, y, &bx, &by);
            opencv(lenses[l], x, y + h, &cx, &cy);
            opencv(lenses[l], x, y - h, &ex, &ey);
            double jt[4] = {(ax - bx) / (2 * h), (cx - ex) / (2 * h), (ay - by) / (2 * h), (cy - ey) / (2 * h)};
            for (int k = 0; k < 4; k++) {
                assert_near(J[k], jt[k], PDE_REAL_IS_FLOAT ? 2e-5 : 1e-8);
            }
        }
    }
}

static void test_undistort_inverts_projection_to_the_stated_accuracy(void **state)
{
    for (int l = 0; l < 4; l++) {
        pde_lens lens = lens_with(lenses[l]);
        double worst = 0;
        for (int j = 0; j <= 800; j += 20) {
            for (int i = 0; i <= 1280; i += 20) {
                pde_real x, y, u, v;
                int rc = pde_lens_undistort(&lens, (pde_real)i, (pde_real)j, &x, &y);
                if (rc != 0) {
                    fail_msg("lens %d: undistort(%d, %d) returned %d", l, i, j, rc);
                }
                pde_real X[3] = {x * PDE_R(150), y * PDE_R(150), PDE_R(150)};
                assert_ok(pde_lens_project(&lens, X, &u, &v));
                worst = fmax(worst, fmax(fabs((double)u - i), fabs((double)v - j)));
            }
        }
        print_message("  lens %d (%s): worst round trip %.2e px\n", l, TEST_REAL_NAME, worst);
        if (!(worst <= PX_TOL)) {
            fail_msg("lens %d: round trip off by %.3g px, allowed %.1g", l, worst, PX_TOL);
        }
    }
}

static void test_project_is_pinhole_plus_distortion(void **state)
{
    pde_lens lens = lens_with(lenses[1]);
    pde_real X[3] = {PDE_R(12.5), PDE_R(-7.25), PDE_R(160)}, u, v;
    assert_ok(pde_lens_project(&lens, X, &u, &v));
    double xd, yd;
    opencv(lenses[1], 12.5 / 160, -7.25 / 160, &xd, &yd);
    assert_near(u, 1400 * xd + 641.2, 1e3 * REL);
    assert_near(v, 1390 * yd + 398.7, 1e3 * REL);
    pde_real B[3] = {1, 1, 0};
    assert_int_equal(pde_lens_project(&lens, B, &u, &v), PDE_EDOM);
    B[2] = pde_nan();
    assert_int_equal(pde_lens_project(&lens, B, &u, &v), PDE_EDOM);
    /* a distortion that folds over cannot be inverted out there */
    const double fold[5] = {-4, 0, 0, 0, 0};
    pde_lens f = lens_with(fold);
    pde_real x, y;
    assert_int_equal(pde_lens_undistort(&f, PDE_R(1280), PDE_R(800), &x, &y), PDE_ECONV);
    assert_int_equal(pde_lens_undistort(&f, pde_nan(), PDE_R(8), &x, &y), PDE_EDOM);
}

static pde_rig spec_rig(void)
{
    pde_rig r;
    r.camera = lens_with(lenses[1]);
    r.projector = lens_with(lenses[2]);
    r.projector.width = 1024;
    r.projector.height = 768;
    double a = 20 * M_PI / 180;
    const double R[9] = {cos(a), 0, sin(a), 0, 1, 0, -sin(a), 0, cos(a)};
    for (int i = 0; i < 9; i++) {
        r.R[i] = (pde_real)R[i];
    }
    r.t[0] = PDE_R(-56.3816);
    r.t[1] = PDE_R(0);
    r.t[2] = PDE_R(20.5212);
    return r;
}

static void test_lens_and_rig_checks_refuse_bad_calibrations(void **state)
{
    pde_rig r = spec_rig();
    assert_ok(pde_rig_check(&r));
    pde_lens l = r.camera;
    l.fx = 0;
    assert_int_equal(pde_lens_check(&l), PDE_EINVAL);
    l = r.camera;
    l.cy = pde_nan();
    assert_int_equal(pde_lens_check(&l), PDE_EDOM);
    l = r.camera;
    l.dist[4] = 10;
    assert_int_equal(pde_lens_check(&l), PDE_EINVAL);
    l = r.camera;
    l.width = 16385;
    assert_int_equal(pde_lens_check(&l), PDE_EINVAL);
    pde_rig b = r;
    b.R[0] *= PDE_R(1.01); /* not orthonormal */
    assert_int_equal(pde_rig_check(&b), PDE_EINVAL);
    b = r;
    for (int i = 0; i < 3; i++) {
        b.R[i] = -b.R[i]; /* a reflection: det -1 */
    }
    assert_int_equal(pde_rig_check(&b), PDE_EINVAL);
    b = r;
    b.t[0] = b.t[1] = b.t[2] = 0;
    assert_int_equal(pde_rig_check(&b), PDE_EINVAL);
    b = r;
    b.t[1] = pde_inf();
    assert_int_equal(pde_rig_check(&b), PDE_EDOM);
    assert_int_equal(pde_rig_check(NULL), PDE_EINVAL);
}

static void test_camera_points_map_into_the_projector_frame(void **state)
{
    pde_rig r = spec_rig();
    pde_real Xc[3] = {PDE_R(10), PDE_R(-5), PDE_R(150)}, Xp[3];
    pde_rig_to_projector(&r, Xc, Xp);
    for (int i = 0; i < 3; i++) {
        double want = (double)r.t[i];
        for (int j = 0; j < 3; j++) {
            want += (double)r.R[3 * i + j] * (double)Xc[j];
        }
        assert_near(Xp[i], want, 1e3 * REL);
    }
    /* the spec's rig: the point 150 mm ahead is in front of both, near both centres */
    pde_real Xa[3] = {0, 0, PDE_R(150)}, u, v;
    pde_rig_to_projector(&r, Xa, Xp);
    assert_true(Xp[2] > 0);
    assert_ok(pde_lens_project(&r.projector, Xp, &u, &v));
    assert_true(u > 400 && u < 620);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_distortion_is_the_opencv_formula_with_its_jacobian),
        cmocka_unit_test(test_undistort_inverts_projection_to_the_stated_accuracy),
        cmocka_unit_test(test_project_is_pinhole_plus_distortion),
        cmocka_unit_test(test_lens_and_rig_checks_refuse_bad_calibrations),
        cmocka_unit_test(test_camera_points_map_into_the_projector_frame),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
