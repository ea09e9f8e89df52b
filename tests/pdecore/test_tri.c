/* Triangulation: points of known position projected through both (distorting) lenses
 * are recovered; a decoded capture of tilted planes gives those planes; the depth
 * uncertainty matches the noise it predicts. */
#include "testkit.h"
#include "slscene.h"
#include "pdecore/tri.h"

#if defined(PDE_REAL_FLOAT)
#define POINT_TOL 2e-3 /* mm: float rays (5e-7) and column tolerance (1e-3 px) */
#else
#define POINT_TOL 1e-6
#endif

/* the grid's depth table (pdecore/tri.h): its column bound, px; the exact solve's, for
 * the pixels it hands back (and every pixel of a build without the table); the rounding
 * of the rays and of the depth itself on top (mm) */
#if defined(PDE_REAL_FLOAT)
#define DEPTH_BOUND_PX 5e-4
#define EXACT_BOUND_PX 1e-3
#define DEPTH_FLOOR_MM 3e-4
#else
#define DEPTH_BOUND_PX 1e-4
#define EXACT_BOUND_PX 1e-9
#define DEPTH_FLOOR_MM 1e-8
#endif

#ifdef TESTKIT_MINI
#define TW 40
#define TH 24
#else
#define TW 320
#define TH 200
#endif

static double urand(uint64_t *s)
{
    *s = *s * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(*s >> 11) / 9007199254740992.0;
}

typedef struct trictx {
    pde_rig rig;
    pde_tri tri;
    void *work;
} trictx;

static void tri_setup(trictx *c, const scene *s)
{
    scene_to_rig(s, &c->rig);
    size_t ws;
    ws = pde_tri_workspace_size(&c->rig);
    assert_true(ws > 0);
    c->work = malloc(ws);
    assert_ok(pde_tri_init(&c->tri, &c->rig, c->work, ws));
}

/* camera pixel coordinates of a camera-frame point, through the camera's distortion */
static void cam_project(const scene *s, const double X[3], double *cu, double *cv)
{
    double xd, yd;
    lens_distort_d(s->cdist, X[0] / X[2], X[1] / X[2], &xd, &yd);
    *cu = s->cfx * xd + s->ccx;
    *cv = s->cfy * yd + s->ccy;
}

static void check_points(scene *s, const char *what)
{
    trictx c;
    tri_setup(&c, s);
    uint64_t seed = 42;
    double worst = 0;
    int tried = 0;
#ifdef TESTKIT_MINI
    const int want = 200;
#else
    const int want = 1500;
#endif
    for (int n = 0; n < 4000 && tried < want; n++) {
        /* a point in the camera's view, 100 to 250 mm away */
        double z = 100 + 150 * urand(&seed);
        double X[3] = {(urand(&seed) - 0.5) * 0.9 * z * s->cw / s->cfx,
                       (urand(&seed) - 0.5) * 0.9 * z * s->ch / s->cfy, z};
        double cu, cv, u, v;
        cam_project(s, X, &cu, &cv);
        if (!scene_project(s, X, &u, &v) || u < 0 || u > s->pw - 1 || v < 0 || v > s->ph - 1) {
            continue;
        }
        tried++;
        pde_real got[3], g;
        int rc = pde_tri_point(&c.tri, (pde_real)cu, (pde_real)cv, (pde_real)u, got, &g);
        if (rc != 0) {
            fail_msg("%s: point (%.3f %.3f %.3f): pde_tri_point returned %d", what, X[0], X[1],
                     X[2], rc);
        }
        double e = sqrt(pow((double)got[0] - X[0], 2) + pow((double)got[1] - X[1], 2) +
                        pow((double)got[2] - X[2], 2));
        worst = fmax(worst, e);
        if (!(e <= POINT_TOL)) {
            fail_msg("%s: point (%.6f %.6f %.6f) came back (%.6f %.6f %.6f), off by %.3g mm, "
                     "allowed %.1g", what, X[0], X[1], X[2], (double)got[0], (double)got[1],
                     (double)got[2], e, POINT_TOL);
        }
    }
    print_message("  %s (%s): %d points, worst error %.2e mm\n", what, TEST_REAL_NAME, tried, worst);
    assert_true(tried >= want);
    free(c.work);
}

#ifdef TESTKIT_MINI
#define PW 160 /* the rays of a full 1280 x 800 camera do not fit the target's RAM */
#define PH 100
#else
#define PW 1280
#define PH 800
#endif

static void test_projected_points_are_recovered_with_distortion(void **state)
{
    scene s;
    scene_rig(&s, PW, PH, 1.0);
    scene_distort(&s);
    check_points(&s, "both lenses distorting");
    scene_rig(&s, PW, PH, 1.0);
    check_points(&s, "pinhole lenses");
    scene_rig(&s, PW, PH, 1.0);
    scene_distort(&s);
    memset(s.pdist, 0, sizeof s.pdist);
    check_points(&s, "camera distorting, pinhole projector");
}

/* Every pixel centre of a tilted plane, its column computed exactly: the grid path
 * gives the plane's points (pde_real input to POINT_TOL; Q16.16 input to the Q16
 * quantisation of the column). */
static void test_grid_recovers_the_points_of_every_pixel(void **state)
{
    for (int pin = 0; pin < 2; pin++) {
        scene s;
        scene_rig(&s, TW, TH, 1.0);
        if (!pin) {
            scene_distort(&s);
        }
        scene_plane(&s, 0.3, -0.2, 160);
        scene_truth(&s);
        trictx c;
        tri_setup(&c, &s);
        size_t n = (size_t)TW * TH;
        pde_real *x = malloc(n * sizeof *x), *Z = malloc(n * sizeof *Z), *X = malloc(n * sizeof *X);
        pde_real *Y = malloc(n * sizeof *Y), *S = malloc(n * sizeof *S);
        int32_t *xq = malloc(n * 4);
        size_t lit = 0;
        for (size_t i = 0; i < n; i++) {
            x[i] = s.lit[i] ? (pde_real)s.u[i] : pde_nan();
            xq[i] = s.lit[i] ? (int32_t)floor(s.u[i] * 65536 + 0.5) : PDE_SL_X_INVALID;
            lit += s.lit[i];
        }
        size_t valid;
        assert_ok(pde_tri_points(&c.tri, x, NULL, 0, PDE_R(0.1), X, Y, Z, S, &valid));
        assert_int_equal(valid, lit);
        double worst = 0, worst_q = 0;
        for (size_t i = 0; i < n; i++) {
            if (!s.lit[i]) {
                assert_true(isnan((double)Z[i]) && isnan((double)S[i]));
                continue;
            }
            double e = sqrt(pow((double)X[i] - s.X[3 * i], 2) + pow((double)Y[i] - s.X[3 * i + 1], 2) +
                            pow((double)Z[i] - s.X[3 * i + 2], 2));
            worst = fmax(worst, e);
            assert_true(S[i] > 0);
        }
        assert_ok(pde_tri_points_fx(&c.tri, xq, NULL, 0, PDE_R(0.1), NULL, NULL, Z, S, &valid));
        assert_int_equal(valid, lit);
        for (size_t i = 0; i < n; i++) {
            if (s.lit[i]) {
                /* 2^-17 px of column and the depth table's bound, times |dZ/du|
                 * (sigma_z / 0.1 px) */
                double tol = POINT_TOL + (double)S[i] / 0.1 * (pow(2, -17) * 1.01 + DEPTH_BOUND_PX);
                double e = fabs((double)Z[i] - s.X[3 * i + 2]);
                worst_q = fmax(worst_q, e);
                if (!(e <= tol)) {
                    fail_msg("pixel %zu: Q16 depth %.9f, expected %.9f within %.2g", i,
                             (double)Z[i], s.X[3 * i + 2], tol);
                }
            }
        }
        print_message("  grid, %s projector: %zu points, worst %.2e mm (real x), %.2e mm depth "
                      "(Q16 x)\n", pin ? "pinhole" : "distorting", lit, worst, worst_q);
        if (!(worst <= POINT_TOL)) {
            fail_msg("grid points off by %.3g mm, allowed %.1g", worst, POINT_TOL);
        }
        free(x);
        free(X);
        free(Y);
        free(Z);
        free(S);
        free(xq);
        free(c.work);
        scene_free(&s);
    }
}

/* Bands of rows (pde_tri_points_fx_rows) give the whole grid's bits: X, Y, Z, sigma and
 * the valid count, on a pinhole and a distorting projector, with and without levels,
 * for bands that start at any row (a width that is no multiple of the vector lanes). */
static void test_bands_of_rows_give_the_whole_grid(void **state)
{
    (void)state;
    for (int pin = 0; pin < 2; pin++) {
        scene s;
        scene_rig(&s, TW + 3, TH, 1.0); /* odd width: band starts fall inside the lanes */
        if (!pin) {
            scene_distort(&s);
        }
        scene_plane(&s, 0.3, -0.2, 160);
        scene_truth(&s);
        trictx c;
        tri_setup(&c, &s);
        const size_t n = (size_t)s.cw * s.ch;
        int32_t *xq = malloc(n * 4);
        uint16_t *mod = malloc(n * 2);
        uint8_t *lv = malloc(n);
        pde_real *out[2][4];
        for (int a = 0; a < 2; a++) {
            for (int b = 0; b < 4; b++) {
                out[a][b] = malloc(n * sizeof(pde_real));
            }
        }
        for (size_t i = 0; i < n; i++) {
            xq[i] = s.lit[i] ? (int32_t)floor(s.u[i] * 65536 + 0.5) : PDE_SL_X_INVALID;
            mod[i] = (uint16_t)(40 + i % 300);
            lv[i] = (uint8_t)(i % 7 == 0 ? 0 : i % 5);
        }
        for (int with_levels = 0; with_levels < 2; with_levels++) {
            const uint8_t *L = with_levels ? lv : NULL;
            size_t whole;
            assert_ok(pde_tri_points_fx_levels(&c.tri, xq, mod, L, PDE_R(0.05), PDE_R(0.01),
                                               out[0][0], out[0][1], out[0][2], out[0][3], &whole));
            static const int cuts[] = {0, 1, 7, 8, TH / 2 - 1, TH / 2, TH - 1, TH}; /* increasing for TH >= 18 */
            size_t sum = 0;
            for (size_t j = 0; j + 1 < sizeof cuts / sizeof cuts[0]; j++) {
                size_t v;
                assert_ok(pde_tri_points_fx_rows(&c.tri, cuts[j], cuts[j + 1], xq, mod, L,
                                                 PDE_R(0.05), PDE_R(0.01), out[1][0], out[1][1],
                                                 out[1][2], out[1][3], &v));
                sum += v;
            }
            assert_int_equal(sum, whole);
            for (int b = 0; b < 4; b++) {
                assert_memory_equal(out[0][b], out[1][b], n * sizeof(pde_real));
            }
        }
        size_t v;
        assert_int_equal(pde_tri_points_fx_rows(&c.tri, 3, 2, xq, mod, NULL, 0, 0, NULL, NULL,
                                                out[1][2], NULL, &v), PDE_EINVAL);
        assert_int_equal(pde_tri_points_fx_rows(&c.tri, 0, TH + 1, xq, mod, NULL, 0, 0, NULL,
                                                NULL, out[1][2], NULL, &v), PDE_EINVAL);
        for (int a = 0; a < 2; a++) {
            for (int b = 0; b < 4; b++) {
                free(out[a][b]);
            }
        }
        free(xq);
        free(mod);
        free(lv);
        free(c.work);
        scene_free(&s);
    }
}

/* The ray table's bound (pdecore/tri.h): every pixel's ray within RAY_BOUND_PX of the
 * exact undistortion (slscene.h's own double Newton), on the example rig with the
 * distortion of a real camera, on slscene's strong distortion, and on a fisheye-like
 * one whose corners leave the lens's invertible range (cells solved one by one there). */
#if defined(PDE_REAL_FLOAT)
#define RAY_BOUND_PX 1e-3
#else
#define RAY_BOUND_PX 1e-9
#endif

static double check_rays(const scene *s, const char *what, size_t *fallback)
{
    trictx c;
    tri_setup(&c, s);
    const size_t n = (size_t)s->cw * (size_t)s->ch;
    double worst = 0;
    size_t none = 0, folded = 0;
    for (int j = 0; j < s->ch; j++) {
        for (int i = 0; i < s->cw; i++) {
            size_t k = (size_t)j * (size_t)s->cw + (size_t)i;
            pde_real ex, ey;
            int exact = pde_lens_undistort(&c.rig.camera, (pde_real)i, (pde_real)j, &ex, &ey);
            const pde_real gx = c.tri.rays[k], gy = c.tri.rays[n + k];
            if (exact != 0) {
                /* no ray where the lens cannot be inverted */
                if (!isnan((double)gx)) {
                    fail_msg("%s: pixel (%d, %d) has a ray, but the lens is not invertible there", what, i, j);
                }
                none++;
                continue;
            }
            if (isnan((double)gx)) {
                fail_msg("%s: pixel (%d, %d) has no ray", what, i, j);
            }
            double x, y;
            lens_undistort_d(s->cdist, (i - s->ccx) / s->cfx, (j - s->ccy) / s->cfy, &x, &y);
            /* next to a fold the ray is ill-conditioned for any solver: the bound holds
             * where the lens compresses the image by at most 5x (det J >= 0.2) */
            double ax, ay, bx, by, cx2, cy2, h = 1e-6;
            lens_distort_d(s->cdist, x, y, &ax, &ay);
            lens_distort_d(s->cdist, x + h, y, &bx, &by);
            lens_distort_d(s->cdist, x, y + h, &cx2, &cy2);
            if (((bx - ax) * (cy2 - ay) - (cx2 - ax) * (by - ay)) / (h * h) < 0.2) {
                folded++;
                continue;
            }
            double e = fmax(fabs((double)gx - x) * s->cfx, fabs((double)gy - y) * s->cfy);
            worst = fmax(worst, e);
            if (!(e <= RAY_BOUND_PX)) {
                fail_msg("%s: pixel (%d, %d): ray off by %.3g px, bound %.1g", what, i, j, e, RAY_BOUND_PX);
            }
        }
    }
    print_message("  rays, %s (%s): worst %.2e px, %zu of %zu pixels solved one by one, %zu without a ray, "
                  "%zu next to the fold\n", what, TEST_REAL_NAME, worst, c.tri.ray_fallback_px, n, none, folded);
    *fallback = c.tri.ray_fallback_px;
    free(c.work);
    return worst;
}

static void test_ray_table_is_within_its_bound(void **state)
{
    scene s;
    size_t fb;
    /* a real camera's lens (the distortion of an OpenCV calibration of a 1280 x 800
     * machine-vision camera): interpolated everywhere */
    scene_rig(&s, PW, PH, 1.0);
    const double real[5] = {-0.08, 0.05, 0.0005, -0.0003, 0};
    memcpy(s.cdist, real, sizeof real);
    check_rays(&s, "moderate distortion", &fb);
    assert_int_equal(fb, 0);
    scene_rig(&s, PW, PH, 1.0);
    scene_distort(&s);
    check_rays(&s, "strong distortion", &fb);
    /* barrel distortion that folds over before the corners: some cells must fall back */
    scene_rig(&s, PW, PH, 1.0);
    const double fold[5] = {-0.8, 0, 0, 0, 0};
    memcpy(s.cdist, fold, sizeof fold);
    check_rays(&s, "folding distortion", &fb);
    assert_true(fb > 0);
}

/* The depth table's bound (pdecore/tri.h): on every pixel of a 1280 x 800 camera, for
 * planes at 100, 160 and 250 mm, the grid's depth from the Q16 column is within
 * DEPTH_BOUND_PX x |dZ/du| (+ DEPTH_FLOOR_MM of rounding; EXACT_BOUND_PX where some
 * cells are solved exactly) of the exact depth for that
 * column (slscene.h's own double formulas, Newton on the depth), on the weak
 * projector lens and slscene's strong one, behind the moderate, strong and folding
 * camera lenses of the ray table's test. Where the table is built (the vector builds)
 * no cell falls back on the smooth lenses. */

/* the depth along ray d at which the projector sees column u, and dZ/du there */
static double exact_depth(const scene *s, const double d[3], double u, double z, double *dzdu)
{
    for (int it = 0; it < 30; it++) {
        double X0[3] = {d[0] * z, d[1] * z, z}, h = 1e-5 * z;
        double X1[3] = {d[0] * (z + h), d[1] * (z + h), z + h}, X2[3] = {d[0] * (z - h), d[1] * (z - h), z - h};
        double u0, u1, u2, v;
        if (!scene_project(s, X0, &u0, &v) || !scene_project(s, X1, &u1, &v) || !scene_project(s, X2, &u2, &v)) {
            return NAN;
        }
        double fp = (u1 - u2) / (2 * h), dz = (u0 - u) / fp;
        *dzdu = 1 / fp;
        z -= dz;
        if (fabs(dz) < 1e-12 * z) {
            break;
        }
    }
    return z;
}

static void check_depths(scene *s, const char *what, size_t *fallback)
{
    trictx c;
    tri_setup(&c, s);
    const size_t n = (size_t)s->cw * (size_t)s->ch;
    int32_t *xq = malloc(n * sizeof *xq);
    pde_real *Z = malloc(n * sizeof *Z);
    double *zr = malloc(n * sizeof *zr), *gr = malloc(n * sizeof *gr);
    assert_non_null(xq);
    assert_non_null(Z);
    assert_non_null(zr);
    assert_non_null(gr);
    const double depths[3] = {100, 160, 250};
    /* the table's bound where every pixel is in its cells, else also the exact solve's */
    const double bound = c.tri.dtab != NULL && c.tri.depth_fallback_px == 0 ? DEPTH_BOUND_PX
                         : fmax(DEPTH_BOUND_PX, EXACT_BOUND_PX);
    double worst = 0, worst_mm = 0;
    size_t lit = 0;
    for (int k = 0; k < 3; k++) {
        for (int j = 0; j < s->ch; j++) {
            for (int i = 0; i < s->cw; i++) {
                size_t q = (size_t)j * (size_t)s->cw + (size_t)i;
                double d[3], u, v;
                scene_ray(s, i, j, d);
                double X[3] = {d[0] * depths[k], d[1] * depths[k], depths[k]};
                xq[q] = PDE_SL_X_INVALID;
                zr[q] = NAN;
                /* pixels with a ray that is the exact one (not those next to a fold) */
                if (isnan((double)c.tri.rays[q]) ||
                    fabs((double)c.tri.rays[q] - d[0]) * s->cfx > 1e-3 ||
                    fabs((double)c.tri.rays[n + q] - d[1]) * s->cfy > 1e-3 ||
                    !scene_project(s, X, &u, &v) || !(u >= 0 && u <= s->pw - 1 && v >= 0 && v <= s->ph - 1)) {
                    continue;
                }
                xq[q] = (int32_t)floor(u * 65536 + 0.5);
                zr[q] = exact_depth(s, d, xq[q] / 65536.0, depths[k], &gr[q]);
            }
        }
        size_t valid;
        assert_ok(pde_tri_points_fx(&c.tri, xq, NULL, 0, PDE_R(0.1), NULL, NULL, Z, NULL, &valid));
        for (size_t q = 0; q < n; q++) {
            if (xq[q] == PDE_SL_X_INVALID) {
                continue;
            }
            lit++;
            double e = fabs((double)Z[q] - zr[q]), b = fabs(gr[q]);
            worst = fmax(worst, (e - DEPTH_FLOOR_MM) / b);
            worst_mm = fmax(worst_mm, e);
            if (!(e <= bound * b + DEPTH_FLOOR_MM)) {
                fail_msg("%s: pixel (%d, %d) at %.0f mm: depth %.9f, exact %.9f (off %.3g mm, bound %.3g)",
                         what, (int)(q % (size_t)s->cw), (int)(q / (size_t)s->cw), depths[k], (double)Z[q],
                         zr[q], e, bound * b + DEPTH_FLOOR_MM);
            }
        }
    }
    print_message("  depths, %s (%s): %lu points, worst %.2e mm, %.2e px x |dZ/du| beyond the floor, "
                  "%lu of %lu pixels solved exactly\n", what, TEST_REAL_NAME, (unsigned long)lit, worst_mm,
                  worst, (unsigned long)c.tri.depth_fallback_px, (unsigned long)n);
    assert_true(lit > n);
    *fallback = c.tri.depth_fallback_px;
    free(xq);
    free(Z);
    free(zr);
    free(gr);
    free(c.work);
}

static void test_depth_table_is_within_its_bound(void **state)
{
    const double real[5] = {-0.08, 0.05, 0.0005, -0.0003, 0}, fold[5] = {-0.8, 0, 0, 0, 0};
    const double weak[5] = {0.03, -0.01, 0, 0, 0};
    for (int pl = 0; pl < 2; pl++) {
        for (int cl = 0; cl < 3; cl++) {
            scene s;
            size_t fb;
            char what[64];
            scene_rig(&s, PW, PH, 1.0);
            scene_distort(&s);
            if (cl != 1) {
                memcpy(s.cdist, cl == 0 ? real : fold, sizeof real);
            }
            if (pl == 0) {
                memcpy(s.pdist, weak, sizeof weak);
            }
            snprintf(what, sizeof what, "%s camera, %s projector", cl == 0 ? "moderate" : cl == 1 ? "strong" : "folding",
                     pl == 0 ? "weak" : "strong");
            check_depths(&s, what, &fb);
#if defined(__SSE2__) || defined(__ARM_NEON)
            if (cl < 2) {
                assert_int_equal(fb, 0);
            }
#endif
        }
    }
}

static void test_depth_derivative_matches_finite_differences(void **state)
{
    scene s;
    scene_rig(&s, PW, PH, 1.0);
    scene_distort(&s);
    trictx c;
    tri_setup(&c, &s);
    const double f = PW / 1280.0;
    const double px[][3] = {{640 * f, 400 * f, 512}, {100 * f, 700 * f, 300}, {1200 * f, 80 * f, 700}};
    for (int k = 0; k < 3; k++) {
        pde_real X0[3], X1[3], X2[3], g;
        const pde_real h = PDE_REAL_IS_FLOAT ? PDE_R(0.5) : PDE_R(1e-3);
        assert_ok(pde_tri_point(&c.tri, (pde_real)px[k][0], (pde_real)px[k][1], (pde_real)px[k][2], X0, &g));
        assert_ok(pde_tri_point(&c.tri, (pde_real)px[k][0], (pde_real)px[k][1], (pde_real)px[k][2] + h, X1, NULL));
        assert_ok(pde_tri_point(&c.tri, (pde_real)px[k][0], (pde_real)px[k][1], (pde_real)px[k][2] - h, X2, NULL));
        double fd = ((double)X1[2] - (double)X2[2]) / (2 * (double)h);
        assert_rel(g, fd, 1e-3, 1e-6);
    }
    free(c.work);
}

/* ---- decoded captures ------------------------------------------------------------------- */

typedef struct fit {
    double rms;      /* perpendicular residual, mm */
    double angle;    /* angle between fitted and true normals, degrees */
    double offset;   /* |fitted - true| distance along the normal at the centre, mm */
    size_t n;
} fit;

/* least squares Z = a X + b Y + c */
static fit fit_plane(const scene *s, const pde_real *X, const pde_real *Y, const pde_real *Z, size_t n)
{
    double A[3][3] = {{0}}, r[3] = {0};
    size_t m = 0;
    for (size_t i = 0; i < n; i++) {
        if (isnan((double)Z[i])) {
            continue;
        }
        double v[3] = {(double)X[i], (double)Y[i], 1};
        for (int p = 0; p < 3; p++) {
            for (int q = 0; q < 3; q++) {
                A[p][q] += v[p] * v[q];
            }
            r[p] += v[p] * (double)Z[i];
        }
        m++;
    }
    /* Cramer */
    double det = A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) -
                 A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
                 A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
    double sol[3];
    for (int k = 0; k < 3; k++) {
        double B[3][3];
        memcpy(B, A, sizeof B);
        for (int p = 0; p < 3; p++) {
            B[p][k] = r[p];
        }
        sol[k] = (B[0][0] * (B[1][1] * B[2][2] - B[1][2] * B[2][1]) -
                  B[0][1] * (B[1][0] * B[2][2] - B[1][2] * B[2][0]) +
                  B[0][2] * (B[1][0] * B[2][1] - B[1][1] * B[2][0])) / det;
    }
    double nn = sqrt(sol[0] * sol[0] + sol[1] * sol[1] + 1);
    double se = 0;
    for (size_t i = 0; i < n; i++) {
        if (!isnan((double)Z[i])) {
            double e = ((double)Z[i] - sol[0] * (double)X[i] - sol[1] * (double)Y[i] - sol[2]) / nn;
            se += e * e;
        }
    }
    fit f;
    f.n = m;
    f.rms = sqrt(se / (double)m);
    double fn[3] = {-sol[0] / nn, -sol[1] / nn, 1 / nn};
    double dot = fn[0] * s->n[0] + fn[1] * s->n[1] + fn[2] * s->n[2];
    f.angle = acos(fmin(1.0, fabs(dot))) * 180 / M_PI;
    /* the fitted plane's Z on the optical axis against the true one */
    f.offset = fabs(sol[2] - s->dist / s->n[2]) * fabs(s->n[2]);
    return f;
}

/* Renders and decodes a capture of the scene (standard set, fx path), triangulates it. */
static fit decode_and_fit(scene *s, uint64_t seed, double noise_dn, double *sigma_mean,
                          double *valid_frac)
{
    pde_pattern pats[32];
    int n;
    assert_ok(pde_pattern_standard_set(1024, pats, 32, &n));
    pde_sl_config cfg = scene_config(s, pats, n);
    size_t np = (size_t)s->cw * s->ch, ws;
    assert_ok(pde_sl_check(&cfg));
    ws = pde_sl_workspace_size(&cfg);
    void *work = malloc(ws);
    pde_sl_decoder *dec = malloc(sizeof *dec);
    assert_ok(pde_sl_init(dec, &cfg, work, ws));
    int32_t *xq = malloc(np * 4);
    uint16_t *mod = malloc(np * 2);
    uint8_t *st = malloc(np);
    int err = scene_decode(s, &cfg, NULL, PDE_SL_Y16, seed, xq, mod, st, NULL, NULL, NULL);
    assert_int_equal(err, 0);
    pde_real k, fl;
    pde_sl_sigma_model(dec, (pde_real)noise_dn, &k, &fl);
    trictx c;
    tri_setup(&c, s);
    pde_real *X = malloc(np * sizeof *X), *Y = malloc(np * sizeof *Y), *Z = malloc(np * sizeof *Z);
    pde_real *S = malloc(np * sizeof *S);
    size_t valid;
    assert_ok(pde_tri_points_fx(&c.tri, xq, mod, k, fl, X, Y, Z, S, &valid));
    size_t lit = 0;
    double ssum = 0;
    for (size_t i = 0; i < np; i++) {
        lit += s->lit[i];
        if (!isnan((double)Z[i])) {
            ssum += (double)S[i] * (double)S[i];
        }
    }
    fit f = fit_plane(s, X, Y, Z, np);
    *sigma_mean = sqrt(ssum / (double)valid);
    *valid_frac = (double)valid / (double)lit;
    free(X);
    free(Y);
    free(Z);
    free(S);
    free(c.work);
    free(xq);
    free(mod);
    free(st);
    free(dec);
    free(work);
    return f;
}

static void test_tilted_planes_fit_within_the_depth_target(void **state)
{
    static const double tilts[][2] = {{0, 0}, {0.35, 0}, {0, 0.5}, {-0.4, 0.3}, {0.6, -0.2}};
#ifdef TESTKIT_MINI
    const int ncase = 2;
#else
    const int ncase = 5;
#endif
    for (int t = 0; t < ncase; t++) {
        scene s;
        scene_rig(&s, TW, TH, 1.0);
        scene_distort(&s);
        scene_plane(&s, tilts[t][0], tilts[t][1], 150);
        s.continuous = 1;
#ifndef TESTKIT_MINI
        s.blur = 2.4;  /* skin (the blurred Gray code is slow to render in soft double) */
#endif
        s.noise = 2;   /* read noise, realism level 1 (docs/design.md) */
        scene_truth(&s);
        double sig, vf;
        fit f = decode_and_fit(&s, 100 + (uint64_t)t, 2.0, &sig, &vf);
        print_message("  tilt %5.1f deg about x, %5.1f about y: %zu points (%.1f%% of lit), "
                      "residual %.4f mm rms, predicted %.4f, normal off %.3f deg, offset %.4f mm\n",
                      tilts[t][0] * 180 / M_PI, tilts[t][1] * 180 / M_PI, f.n, 100 * vf, f.rms,
                      sig, f.angle, f.offset);
        /* this test's bound: depth rms <= 0.1 mm at 150 mm */
        if (!(f.rms <= 0.1)) {
            fail_msg("tilt %d: plane residual %.4f mm rms, target 0.1", t, f.rms);
        }
        if (!(f.angle <= 0.1 && f.offset <= 0.05)) {
            fail_msg("tilt %d: fitted plane off by %.3f deg and %.4f mm", t, f.angle, f.offset);
        }
        if (!(vf >= 0.98)) {
            fail_msg("tilt %d: %.2f%% of lit pixels valid, expected >= 98%%", t, 100 * vf);
        }
        /* the predicted depth noise explains the residual */
        if (!(f.rms >= 0.6 * sig && f.rms <= 1.6 * sig)) {
            fail_msg("tilt %d: residual %.4f mm against a predicted %.4f mm", t, f.rms, sig);
        }
        scene_free(&s);
    }
}

static void test_invalid_inputs_and_rigs_are_refused(void **state)
{
    scene s;
    scene_rig(&s, 32, 20, 1.0);
    pde_rig rig;
    scene_to_rig(&s, &rig);
    size_t ws;
    ws = pde_tri_workspace_size(&rig);
    assert_true(ws > 0);
    void *work = malloc(ws);
    pde_tri t;
    assert_int_equal(pde_tri_init(&t, &rig, work, ws - 1), PDE_ENOSPC);
    pde_rig bad = rig;
    bad.camera.fx = 0;
    assert_int_equal(pde_tri_workspace_size(&bad), 0);
    assert_int_equal(pde_tri_init(&t, &bad, work, ws), PDE_EINVAL);
    bad = rig;
    bad.R[0] = 2;
    assert_int_equal(pde_tri_workspace_size(&bad), 0);
    assert_int_equal(pde_tri_init(&t, &bad, work, ws), PDE_EINVAL);
    assert_int_equal(pde_tri_workspace_size(&rig), ws);
    assert_ok(pde_tri_init(&t, &rig, work, ws));
    pde_real X[3];
    assert_int_equal(pde_tri_point(&t, pde_nan(), 1, 1, X, NULL), PDE_EDOM);
    /* a column whose plane the ray only meets behind the camera */
    assert_int_not_equal(pde_tri_point(&t, 0, 0, 1023, X, NULL), 0);
    int32_t xq[32 * 20];
    pde_real Z[32 * 20];
    for (int i = 0; i < 32 * 20; i++) {
        xq[i] = i % 3 ? PDE_SL_X_INVALID : 512 << 16;
    }
    size_t valid;
    assert_ok(pde_tri_points_fx(&t, xq, NULL, 0, 0, NULL, NULL, Z, NULL, &valid));
    size_t finite = 0;
    for (int i = 0; i < 32 * 20; i++) {
        finite += !isnan((double)Z[i]);
        if (i % 3) {
            assert_true(isnan((double)Z[i]));
        }
    }
    assert_int_equal(finite, valid);
    assert_true(valid > 0);
    assert_int_equal(pde_tri_points_fx(&t, NULL, NULL, 0, 0, NULL, NULL, Z, NULL, NULL), PDE_EINVAL);
    free(work);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_projected_points_are_recovered_with_distortion),
        cmocka_unit_test(test_grid_recovers_the_points_of_every_pixel),
        cmocka_unit_test(test_bands_of_rows_give_the_whole_grid),
        cmocka_unit_test(test_ray_table_is_within_its_bound),
        cmocka_unit_test(test_depth_table_is_within_its_bound),
        cmocka_unit_test(test_depth_derivative_matches_finite_differences),
        cmocka_unit_test(test_tilted_planes_fit_within_the_depth_target),
        cmocka_unit_test(test_invalid_inputs_and_rigs_are_refused),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
