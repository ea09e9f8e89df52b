/*
 * The renderer against independent computations: Gray decoding of a level-0 plane
 * equals the projector column its pixel-centre ray hits (computed here from the lens
 * model), the sensor model's noise, black level, saturation, bit depth and gamma, the
 * subsurface blur's mapping to projector pixels, projector shadows, and the truth maps.
 */
#include "testkit.h"

#include <stdlib.h>
#include <string.h>

#include "pdecore/camera.h"
#include "pdecore/pattern.h"
#include "sim/raycast.h"
#include "sim/render.h"
#include "sim/scene.h"
#include "sim/truth.h"

/* ---- helpers ---------------------------------------------------------------------------- */

/* the plane scene in a tilted pose with distortion on both lenses */
static void tilted_plane(sim_scene *sc, double scale)
{
    assert_int_equal(sim_scene_builtin("plane", sc), 0);
    sc->pose.distance_mm = 160;
    sc->pose.tilt_x_deg = 20;
    sc->pose.tilt_y_deg = -10;
    sc->pose.roll_deg = 30;
    sc->pose.offset_mm[0] = 6;
    sc->pose.offset_mm[1] = -4;
    pde_lens *c = &sc->rig.camera;
    c->dist[0] = -0.12;
    c->dist[1] = 0.05;
    c->dist[2] = 0.001;
    c->dist[3] = -0.0005;
    sc->rig.projector.dist[0] = 0.06;
    sc->rig.projector.dist[3] = 0.0004;
    if (scale != 1.0) {
        c->width = (int)(c->width * scale);
        c->height = (int)(c->height * scale);
        c->fx *= scale;
        c->fy *= scale;
        c->cx = (c->cx + 0.5) * scale - 0.5;
        c->cy = (c->cy + 0.5) * scale - 0.5;
    }
    char err[256];
    if (sim_scene_prepare(sc, err, sizeof err) != 0) {
        fail_msg("prepare: %s", err);
    }
}

/* the test's own ray through camera pixel coordinates (x, y) and its hit on the
 * scene's plane (the skin plane z_skin = 0), and that point's projector coordinates */
static int plane_projector_uv(const sim_scene *sc, double x, double y, double *u, double *v, double X[3])
{
    pde_real nx, ny;
    if (pde_lens_undistort(&sc->rig.camera, x, y, &nx, &ny) != 0) {
        return -1;
    }
    const double o[3] = {0, 0, 0}, e3[3] = {0, 0, 1};
    double P0[3], P1[3];
    sim_skin_to_camera(sc, o, P0);
    sim_skin_to_camera(sc, e3, P1);
    double n[3] = {P1[0] - P0[0], P1[1] - P0[1], P1[2] - P0[2]};
    double d[3] = {nx, ny, 1.0};
    double lam = (n[0] * P0[0] + n[1] * P0[1] + n[2] * P0[2]) / (n[0] * d[0] + n[1] * d[1] + n[2] * d[2]);
    pde_real Xc[3] = {lam * d[0], lam * d[1], lam * d[2]}, Xp[3], uu, vv;
    if (X != NULL) {
        X[0] = Xc[0];
        X[1] = Xc[1];
        X[2] = Xc[2];
    }
    pde_rig_to_projector(&sc->rig, Xc, Xp);
    if (pde_lens_project(&sc->rig.projector, Xp, &uu, &vv) != 0) {
        return -1;
    }
    *u = uu;
    *v = vv;
    return 0;
}

static int gray_full(pde_pattern *p, int proj_width)
{
    int top = pde_pattern_gray_top_bit(proj_width), k = 0;
    memset(p, 0, sizeof(pde_pattern) * (size_t)(2 + 2 * (top + 1)));
    p[k++].kind = PDE_PATTERN_WHITE;
    p[k++].kind = PDE_PATTERN_BLACK;
    for (int b = top; b >= 0; b--) {
        for (int inv = 0; inv < 2; inv++) {
            p[k].kind = PDE_PATTERN_GRAY;
            p[k].bit = b;
            p[k].inverted = inv != 0;
            k++;
        }
    }
    return k;
}

static uint16_t **render_set(sim_renderer *r, const pde_pattern *p, int n, size_t npx, uint64_t seed)
{
    uint16_t **f = calloc((size_t)n, sizeof *f);
    assert_non_null(f);
    for (int k = 0; k < n; k++) {
        f[k] = malloc(sizeof(uint16_t) * npx);
        assert_non_null(f[k]);
        assert_ok(sim_renderer_frame(r, &p[k], 1.0, 0, seed + (uint64_t)k, f[k]));
    }
    return f;
}

static void free_set(uint16_t **f, int n)
{
    for (int k = 0; k < n; k++) {
        free(f[k]);
    }
    free(f);
}

/* Gray code of the frames at pixel p: thresholded at (white + black)/2, or each bit
 * against its inverse */
static int decode(uint16_t **f, int top, int low, size_t p, bool with_inverse)
{
    int thr2 = f[0][p] + f[1][p];
    unsigned g = 0;
    for (int b = top, k = 2; b >= low; b--, k += 2) {
        bool on = with_inverse ? f[k][p] > f[k + 1][p] : 2 * f[k][p] > thr2;
        g = (g << 1) | (on ? 1u : 0u);
    }
    unsigned bin = g;
    for (unsigned s = g >> 1; s != 0; s >>= 1) {
        bin ^= s;
    }
    return (int)bin;
}

/* ---- decoding ------------------------------------------------------------------------------ */

/* decodes Gray bits top..low (which give column >> low) and checks every pixel whose
 * footprint, widened by margin_px, stays between two multiples of 2^low columns */
static void check_decode(int level, double margin_px, int low)
{
    sim_scene sc;
    tilted_plane(&sc, 1.0);
    sim_optics o;
    assert_ok(sim_optics_level(level, &o));
    char err[256];
    sim_renderer *r = sim_renderer_create(&sc, &o, err, sizeof err);
    assert_non_null(r);
    pde_pattern pats[32];
    int n = gray_full(pats, sc.rig.projector.width), top = pde_pattern_gray_top_bit(sc.rig.projector.width);
    const int W = sc.rig.camera.width, H = sc.rig.camera.height;
    uint16_t **f = render_set(r, pats, n, (size_t)W * H, 77);
    long checked = 0, bad_thr = 0, bad_inv = 0, lit_all = 0, bad_all = 0;
    int first_i = -1, first_j = -1, first_want = 0, first_got = 0;
    for (int j = 0; j < H; j++) {
        for (int i = 0; i < W; i++) {
            double u, v;
            if (plane_projector_uv(&sc, i, j, &u, &v, NULL) != 0) {
                continue;
            }
            int col = (int)floor(u + 0.5);
            if (col < 0 || col >= sc.rig.projector.width || v < -0.5 || v >= sc.rig.projector.height - 0.5) {
                continue;
            }
            int want = col >> low;
            /* the camera pixel's footprint in projector columns, from its corners */
            double umin = u, umax = u, vmin = v, vmax = v;
            for (int c = 0; c < 4; c++) {
                double uc, vc;
                if (plane_projector_uv(&sc, i + ((c & 1) ? 0.5 : -0.5), j + ((c & 2) ? 0.5 : -0.5), &uc, &vc, NULL) != 0) {
                    umin = -1e9;
                    break;
                }
                umin = fmin(umin, uc);
                umax = fmax(umax, uc);
                vmin = fmin(vmin, vc);
                vmax = fmax(vmax, vc);
            }
            if (vmin < -0.5 + margin_px || vmax > sc.rig.projector.height - 0.5 - margin_px) {
                continue;
            }
            size_t p = (size_t)j * W + i;
            int got_inv = decode(f, top, low, p, true);
            /* the geometry stores u in single precision: within 1e-4 px of a boundary
             * either column is right */
            double fr = u + 0.5 - floor(u + 0.5);
            if (level == 0 && fr > 1e-4 && fr < 1.0 - 1e-4) {
                lit_all++;
                bad_all += got_inv != want;
            }
            /* farther than the margin from a boundary (column c starts at x = c - 0.5) */
            double step = (double)(1 << low);
            if (floor((umin + 0.5 - margin_px) / step) != floor((umax + 0.5 + margin_px) / step)) {
                continue;
            }
            checked++;
            int got_thr = decode(f, top, low, p, false);
            if (got_thr != want || got_inv != want) {
                if (first_i < 0) {
                    first_i = i;
                    first_j = j;
                    first_want = want;
                    first_got = got_thr;
                }
                bad_thr += got_thr != want;
                bad_inv += got_inv != want;
            }
        }
    }
    free_set(f, n);
    sim_renderer_destroy(r);
    if (bad_thr || bad_inv) {
        fail_msg("level %d: %ld (threshold) and %ld (inverse) of %ld pixels decode wrong; first at (%d, %d): "
                 "expected column %d, got %d", level, bad_thr, bad_inv, checked, first_i, first_j, first_want, first_got);
    }
    if (level == 0 && bad_all != 0) {
        fail_msg("level 0: %ld of %ld lit pixels (near boundaries included) decode wrong", bad_all, lit_all);
    }
    if (checked < 100000) {
        fail_msg("only %ld pixels were far enough from a column boundary (expected > 100000)", checked);
    }
}

static void test_level0_plane_gray_decode_equals_pixel_centre_column(void **state)
{
    check_decode(0, 0.0, 0);
}

static void test_level1_plane_decode_exact_three_sigma_from_boundaries(void **state)
{
    /* defocus 0.7 px, footprint and noise: edges stay in place (symmetric blur); bits
     * 9..3 checked 2.5 projector px (3 sigma) away from their edges */
    check_decode(1, 2.5, 3);
}

/* Complementary patterns add up to white: the blur tables are linear in the pattern, so a
 * Gray frame plus its inverse, and phase steps k and k + N/2, equal white + black at every
 * pixel (noise off; each value rounded, so within 2 DN). A table sample that counts a
 * stripe edge twice (or not at all) breaks this on whole columns. Level-2 optics (defocus,
 * subsurface blur, specular highlights, texture) on the tilted, distorted plane. */
static void test_complementary_patterns_sum_to_white_plus_black(void **state)
{
    sim_scene sc;
    tilted_plane(&sc, 0.5);
    sim_optics o;
    assert_ok(sim_optics_level(2, &o));
    o.read_noise_dn = 0;
    o.e_per_dn = 0;
    sim_renderer *r = sim_renderer_create(&sc, &o, NULL, 0);
    assert_non_null(r);
    pde_pattern pats[40];
    int n = gray_full(pats, sc.rig.projector.width), pa[24], pb[24], npairs = 0;
    for (int k = 2; k < n; k += 2) {
        pa[npairs] = k;
        pb[npairs++] = k + 1;
    }
    for (int k = 0; k < 4; k++) {
        pde_pattern *q = &pats[n + k];
        memset(q, 0, sizeof *q);
        q->kind = PDE_PATTERN_PHASE;
        q->period = 32;
        q->steps = 4;
        q->step = k;
    }
    for (int k = 0; k < 2; k++) {
        pa[npairs] = n + k;
        pb[npairs++] = n + k + 2;
    }
    n += 4;
    const size_t np = (size_t)sc.rig.camera.width * sc.rig.camera.height;
    uint16_t **f = render_set(r, pats, n, np, 5);
    const int maxv = (1 << sc.sensor.bit_depth) - 1;
    long checked = 0, bad = 0, first = -1, first_k = 0, first_d = 0;
    for (int i = 0; i < npairs; i++) {
        for (size_t p = 0; p < np; p++) {
            int w = f[0][p], bl = f[1][p], x = f[pa[i]][p], y = f[pb[i]][p];
            if (w >= maxv || x >= maxv || y >= maxv || w - bl < 50) {
                continue;
            }
            checked++;
            int d = x + y - w - bl;
            if (d > 2 || d < -2) {
                if (first < 0) {
                    first = (long)p;
                    first_k = pa[i];
                    first_d = d;
                }
                bad++;
            }
        }
    }
    free_set(f, n);
    sim_renderer_destroy(r);
    if (bad != 0) {
        fail_msg("%ld of %ld pixel pairs do not add up to white + black; first at pixel %ld of "
                 "frame %d, off by %d DN (expected within 2)", bad, checked, first, first_k, first_d);
    }
    assert_true(checked > 100000);
}

/* ---- the sensor ---------------------------------------------------------------------------- */

static void test_black_pattern_gives_black_level_and_overexposure_saturates(void **state)
{
    sim_scene sc;
    tilted_plane(&sc, 0.25);
    sim_optics o;
    sim_optics_level(0, &o);
    sim_renderer *r = sim_renderer_create(&sc, &o, NULL, 0);
    assert_non_null(r);
    size_t n = (size_t)sc.rig.camera.width * sc.rig.camera.height;
    uint16_t *f = malloc(sizeof(uint16_t) * n);
    pde_pattern black = {PDE_PATTERN_BLACK, PDE_AXIS_X, 0, false, 0, 0, 0};
    pde_pattern white = black;
    white.kind = PDE_PATTERN_WHITE;
    assert_ok(sim_renderer_frame(r, &black, 1.0, 0, 1, f));
    for (size_t p = 0; p < n; p++) {
        if (f[p] != sc.sensor.black_level) {
            fail_msg("pixel %zu = %u, expected the black level %d", p, f[p], sc.sensor.black_level);
        }
    }
    assert_ok(sim_renderer_frame(r, &white, 20.0, 0, 1, f));
    const sim_geom *g = sim_renderer_geom(r);
    long lit = 0;
    for (size_t p = 0; p < n; p++) {
        if ((g->flags[p] & SIM_PX_LIT) && g->irr[p] > 0.3f && g->u[p] > 2 && g->u[p] < 1020 &&
            g->v[p] > 2 && g->v[p] < 764) {
            lit++;
            if (f[p] != 1023) {
                fail_msg("overexposed pixel %zu = %u, expected saturation at 1023", p, f[p]);
            }
        }
    }
    assert_true(lit > 1000);
    free(f);
    sim_renderer_destroy(r);
}

static void test_noise_variance_is_read_plus_shot_noise(void **state)
{
    sim_scene sc;
    tilted_plane(&sc, 0.5);
    sim_optics o;
    sim_optics_level(1, &o);
    o.read_noise_dn = 3.0;
    o.e_per_dn = 4.0;
    sim_optics clean = o;
    clean.read_noise_dn = 0;
    clean.e_per_dn = 0;
    sim_renderer *r = sim_renderer_create(&sc, &o, NULL, 0), *rc = sim_renderer_create(&sc, &clean, NULL, 0);
    assert_non_null(r);
    assert_non_null(rc);
    size_t n = (size_t)sc.rig.camera.width * sc.rig.camera.height;
    uint16_t *a = malloc(sizeof(uint16_t) * n), *b = malloc(sizeof(uint16_t) * n), *c = malloc(sizeof(uint16_t) * n);
    pde_pattern white = {PDE_PATTERN_WHITE, PDE_AXIS_X, 0, false, 0, 0, 0};
    assert_ok(sim_renderer_frame(r, &white, 1.0, 0, 11, a));
    assert_ok(sim_renderer_frame(r, &white, 1.0, 0, 12, b));
    assert_ok(sim_renderer_frame(rc, &white, 1.0, 0, 0, c));
    /* var(a - b) = 2 (read^2 + S/e + 1/12 quantisation) */
    double sd = 0, se = 0, mean_bias = 0;
    long m = 0;
    for (size_t p = 0; p < n; p++) {
        double S = c[p] - sc.sensor.black_level;
        if (S < 100 || S > 900) {
            continue;
        }
        double d = (double)a[p] - b[p];
        sd += d * d;
        se += 2.0 * (9.0 + S / 4.0 + 1.0 / 12.0);
        mean_bias += (double)a[p] - c[p];
        m++;
    }
    assert_true(m > 10000);
    assert_rel(sd / m, se / m, 0.03, 0);
    assert_near(mean_bias / m, 0.0, 0.1);
    free(a);
    free(b);
    free(c);
    sim_renderer_destroy(r);
    sim_renderer_destroy(rc);
}

static void test_bit_depth_scales_signal(void **state)
{
    sim_scene s10, s12;
    tilted_plane(&s10, 0.25);
    tilted_plane(&s12, 0.25);
    s12.sensor.bit_depth = 12;
    s12.sensor.black_level = 64;
    assert_ok(sim_scene_prepare(&s12, NULL, 0));
    sim_optics o;
    sim_optics_level(0, &o);
    sim_renderer *r10 = sim_renderer_create(&s10, &o, NULL, 0), *r12 = sim_renderer_create(&s12, &o, NULL, 0);
    size_t n = (size_t)s10.rig.camera.width * s10.rig.camera.height;
    uint16_t *a = malloc(sizeof(uint16_t) * n), *b = malloc(sizeof(uint16_t) * n);
    pde_pattern white = {PDE_PATTERN_WHITE, PDE_AXIS_X, 0, false, 0, 0, 0};
    assert_ok(sim_renderer_frame(r10, &white, 1.0, 0, 1, a));
    assert_ok(sim_renderer_frame(r12, &white, 1.0, 0, 1, b));
    long m = 0;
    for (size_t p = 0; p < n; p++) {
        assert_true(b[p] <= 4095);
        if (a[p] > 100) {
            /* (b - 64) / (4095 - 64) = (a - 16) / (1023 - 16), within the rounding of each */
            double want = 64 + (a[p] - 16.0) * (4095.0 - 64) / (1023.0 - 16);
            assert_near(b[p], want, 0.5 * 4031.0 / 1007.0 + 0.5 + 1e-9);
            m++;
        }
    }
    assert_true(m > 1000);
    free(a);
    free(b);
    sim_renderer_destroy(r10);
    sim_renderer_destroy(r12);
}

static void test_projector_gamma_error_bends_the_phase_pattern(void **state)
{
    sim_scene sc;
    tilted_plane(&sc, 0.5);
    sim_optics o;
    sim_optics_level(0, &o);
    sim_renderer *r = sim_renderer_create(&sc, &o, NULL, 0);
    size_t n = (size_t)sc.rig.camera.width * sc.rig.camera.height;
    uint16_t *w = malloc(sizeof(uint16_t) * n), *f = malloc(sizeof(uint16_t) * n);
    pde_pattern white = {PDE_PATTERN_WHITE, PDE_AXIS_X, 0, false, 0, 0, 0};
    pde_pattern ph = {PDE_PATTERN_PHASE, PDE_AXIS_X, 0, false, 32.0, 4, 1};
    assert_ok(sim_renderer_frame(r, &white, 1.0, 0, 1, w));
    assert_ok(sim_renderer_frame(r, &ph, 1.0, 1.1, 1, f));
    const int W = sc.rig.camera.width;
    long m = 0;
    for (size_t p = 0; p < n; p++) {
        double u, v;
        if (w[p] < 200 || plane_projector_uv(&sc, (double)(p % W), (double)(p / W), &u, &v, NULL) != 0) {
            continue;
        }
        int col = (int)floor(u + 0.5);
        if (col < 0 || col >= 1024 || fabs(u - col) > 0.45) {
            continue;
        }
        double pv = pde_pattern_value(&ph, col);
        if (pv < 0.1) {
            continue;
        }
        double ratio = (f[p] - 16.0) / (w[p] - 16.0);
        assert_near(ratio, pow(pv, 1.1), 1.0 / (w[p] - 16.0) + 1e-9);
        m++;
    }
    assert_true(m > 10000);
    free(w);
    free(f);
    sim_renderer_destroy(r);
}

/* ---- blur mapping ------------------------------------------------------------------------------ */

static void test_subsurface_sigma_maps_through_the_projector_jacobian(void **state)
{
    sim_scene sc;
    tilted_plane(&sc, 1.0);
    sim_optics o;
    sim_optics_level(2, &o);
    sim_renderer *r = sim_renderer_create(&sc, &o, NULL, 0);
    assert_ok(sim_renderer_set_pose(r, NULL));
    const sim_geom *g = sim_renderer_geom(r);
    const int W = sc.rig.camera.width;
    const int pix[3][2] = {{640, 400}, {200, 150}, {1100, 700}};
    for (int k = 0; k < 3; k++) {
        int i = pix[k][0], j = pix[k][1];
        double u, v, X[3];
        assert_ok(plane_projector_uv(&sc, i, j, &u, &v, X));
        /* the tangent-plane gradient of u, by finite differences along the skin axes */
        const double o0[3] = {0, 0, 0}, e1[3] = {1, 0, 0}, e2[3] = {0, 1, 0};
        double A[3], B[3], C[3];
        sim_skin_to_camera(&sc, o0, A);
        sim_skin_to_camera(&sc, e1, B);
        sim_skin_to_camera(&sc, e2, C);
        double gu2 = 0;
        for (int a = 0; a < 2; a++) {
            const double *E = a == 0 ? B : C;
            pde_real Xe[3], Xp[3], ue, ve;
            for (int q = 0; q < 3; q++) {
                Xe[q] = X[q] + 1e-4 * (E[q] - A[q]);
            }
            pde_rig_to_projector(&sc.rig, Xe, Xp);
            pde_lens_project(&sc.rig.projector, Xp, &ue, &ve);
            gu2 += ((ue - u) / 1e-4) * ((ue - u) / 1e-4);
        }
        /* the pixel footprint: du per camera pixel in x and y */
        double ux, uy, vv;
        assert_ok(plane_projector_uv(&sc, i + 0.5, j, &ux, &vv, NULL));
        double ux0;
        assert_ok(plane_projector_uv(&sc, i - 0.5, j, &ux0, &vv, NULL));
        double uy0;
        assert_ok(plane_projector_uv(&sc, i, j + 0.5, &uy, &vv, NULL));
        assert_ok(plane_projector_uv(&sc, i, j - 0.5, &uy0, &vv, NULL));
        double foot2 = ((ux - ux0) * (ux - ux0) + (uy - uy0) * (uy - uy0)) / 12.0;
        double want = sqrt(0.3 * 0.3 * gu2 + foot2);
        size_t p = (size_t)j * W + i;
        assert_rel(g->su[p], want, 0.01, 0);
        assert_rel(g->su0[p], sqrt(foot2), 0.01, 0);
        assert_near(g->u[p], u, 1e-4);
    }
    sim_renderer_destroy(r);
}

static void test_fringe_contrast_falls_as_the_gaussian_blur_predicts(void **state)
{
    sim_scene sc;
    tilted_plane(&sc, 0.5);
    sim_optics o;
    sim_optics_level(1, &o);
    o.read_noise_dn = 0;
    o.e_per_dn = 0;
    o.ambient = 0;
    o.subsurface_mm = 0.3;
    o.defocus_px = 0.7;
    sim_renderer *r = sim_renderer_create(&sc, &o, NULL, 0);
    assert_ok(sim_renderer_set_pose(r, NULL));
    size_t n = (size_t)sc.rig.camera.width * sc.rig.camera.height;
    const double P = 16.0;
    uint16_t *w = malloc(sizeof(uint16_t) * n), *f[4];
    pde_pattern white = {PDE_PATTERN_WHITE, PDE_AXIS_X, 0, false, 0, 0, 0};
    assert_ok(sim_renderer_frame(r, &white, 1.0, 0, 0, w));
    for (int k = 0; k < 4; k++) {
        pde_pattern ph = {PDE_PATTERN_PHASE, PDE_AXIS_X, 0, false, P, 4, k};
        f[k] = malloc(sizeof(uint16_t) * n);
        assert_ok(sim_renderer_frame(r, &ph, 1.0, 0, 0, f[k]));
    }
    const sim_geom *g = sim_renderer_geom(r);
    double err_max = 0, amp_sum = 0;
    long m = 0;
    for (size_t p = 0; p < n; p++) {
        if (w[p] < 300 || g->u[p] < 20 || g->u[p] > 1000 || g->v[p] < 20 || g->v[p] > 740) {
            continue;
        }
        /* 4-step modulation relative to white */
        double re = (double)f[0][p] - f[2][p], im = (double)f[1][p] - f[3][p];
        double amp = sqrt(re * re + im * im) / (w[p] - 16.0);
        /* the column staircase (box of 1 px) blurred by a Gaussian of the pixel's sigma */
        double sig2 = (double)g->su[p] * g->su[p] + o.defocus_px * o.defocus_px;
        double want = exp(-2.0 * M_PI * M_PI * sig2 / (P * P)) * sin(M_PI / P) / (M_PI / P);
        err_max = fmax(err_max, fabs(amp - want));
        amp_sum += amp;
        m++;
    }
    assert_true(m > 20000);
    /* quantisation (+-0.5 DN on ~500 DN) and the sigma tables' quarter-pixel steps */
    if (err_max > 0.01) {
        fail_msg("fringe modulation off the Gaussian model by up to %.4f (mean %.3f)", err_max, amp_sum / m);
    }
    assert_true(amp_sum / m < 0.8); /* subsurface scattering did blur */
    for (int k = 0; k < 4; k++) {
        free(f[k]);
    }
    free(w);
    sim_renderer_destroy(r);
}

/* ---- geometry: shadows and truth maps ------------------------------------------------------------ */

/* a segment test of the scene's own geometry: does tissue (h >= D) lie between X and L? */
static bool segment_blocked(const sim_scene *sc, const double Xs[3], const double Ls[3])
{
    double d[3] = {Ls[0] - Xs[0], Ls[1] - Xs[1], Ls[2] - Xs[2]};
    double len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (double l = 0.05; l < len; l += 0.01) {
        double P[3] = {Xs[0] + d[0] * l / len, Xs[1] + d[1] * l / len, Xs[2] + d[2] * l / len}, s, t, h;
        if (!sim_local(sc, P, &s, &t, &h, NULL)) {
            continue;
        }
        if (h < sc->d.d_min - 0.01) {
            return false; /* above everything */
        }
        if (h > sim_depth(sc, s, t, NULL, NULL) + 1e-4) {
            return true;
        }
    }
    return false;
}

static void test_projector_shadows_match_a_segment_test(void **state)
{
    sim_scene sc;
    assert_int_equal(sim_scene_builtin("deep-crater", &sc), 0);
    sc.rig.camera.width = 320;
    sc.rig.camera.height = 200;
    sc.rig.camera.fx = sc.rig.camera.fy = 350;
    sc.rig.camera.cx = 159.5;
    sc.rig.camera.cy = 99.5;
    assert_ok(sim_scene_prepare(&sc, NULL, 0));
    sim_optics o;
    sim_optics_level(0, &o);
    sim_renderer *r = sim_renderer_create(&sc, &o, NULL, 0);
    assert_ok(sim_renderer_set_pose(r, NULL));
    const sim_geom *g = sim_renderer_geom(r);
    double Cp[3], Cps[3];
    for (int i = 0; i < 3; i++) {
        Cp[i] = -(sc.rig.R[i] * sc.rig.t[0] + sc.rig.R[3 + i] * sc.rig.t[1] + sc.rig.R[6 + i] * sc.rig.t[2]);
    }
    sim_camera_to_skin(&sc, Cp, Cps);
    long shadowed = 0, lit = 0, disagree = 0, n = 0;
    for (int j = 0; j < 200; j += 2) {
        for (int i = 0; i < 320; i += 2) {
            size_t p = (size_t)j * 320 + i;
            if (!(g->flags[p] & SIM_PX_WOUND)) {
                continue;
            }
            pde_real x, y;
            pde_lens_undistort(&sc.rig.camera, i, j, &x, &y);
            double Xc[3] = {x * g->z[p], y * g->z[p], g->z[p]}, Xs[3];
            sim_camera_to_skin(&sc, Xc, Xs);
            bool blocked = segment_blocked(&sc, Xs, Cps);
            bool renderer_lit = (g->flags[p] & SIM_PX_LIT) != 0;
            /* attached shadow (facing away) is not a segment question */
            if (!renderer_lit && !blocked) {
                continue;
            }
            n++;
            shadowed += !renderer_lit;
            lit += renderer_lit;
            disagree += renderer_lit == blocked;
        }
    }
    assert_true(shadowed > n / 20);
    assert_true(lit > n / 2);
    if (disagree > n / 200) {
        fail_msg("%ld of %ld wound pixels disagree with the segment test (expected < 0.5%%)", disagree, n);
    }
    sim_renderer_destroy(r);
}

static void test_truth_depth_is_the_first_hit_on_the_tissue(void **state)
{
    sim_scene sc;
    assert_int_equal(sim_scene_builtin("bowl-plane", &sc), 0);
    sc.pose.tilt_x_deg = 25;
    assert_ok(sim_scene_prepare(&sc, NULL, 0));
    sim_optics o;
    sim_optics_level(0, &o);
    sim_renderer *r = sim_renderer_create(&sc, &o, NULL, 0);
    assert_ok(sim_renderer_set_pose(r, NULL));
    const sim_geom *g = sim_renderer_geom(r);
    const int W = sc.rig.camera.width, H = sc.rig.camera.height;
    long wound = 0, n = 0;
    for (int j = 0; j < H; j += 7) {
        for (int i = 0; i < W; i += 7) {
            size_t p = (size_t)j * W + i;
            assert_true(isfinite(g->z[p]));
            pde_real x, y;
            pde_lens_undistort(&sc.rig.camera, i, j, &x, &y);
            double Xc[3] = {x * g->z[p], y * g->z[p], g->z[p]}, Xs[3], s, t, h, rho;
            sim_camera_to_skin(&sc, Xc, Xs);
            assert_true(sim_local(&sc, Xs, &s, &t, &h, NULL));
            double gD[2];
            double D = sim_depth(&sc, s, t, gD, &rho);
            /* on the tissue surface, within the float storage of z (F / |grad F| is the
             * distance to it) */
            assert_near((h - D) / sqrt(1.0 + gD[0] * gD[0] + gD[1] * gD[1]), 0.0, 2e-5);
            /* the mask is the wound inside the margin */
            assert_int_equal((g->flags[p] & SIM_PX_WOUND) != 0, rho < 1.0);
            wound += rho < 1.0;
            /* and nothing before it along the ray */
            for (double f = 0.2; f < 0.99995; f += 0.00005 * (1.0 + 200.0 * (f < 0.9))) {
                double P[3] = {Xc[0] * f, Xc[1] * f, Xc[2] * f}, Ps[3], s2, t2, h2;
                sim_camera_to_skin(&sc, P, Ps);
                sim_local(&sc, Ps, &s2, &t2, &h2, NULL);
                if (h2 > -0.01 && h2 > sim_depth(&sc, s2, t2, NULL, NULL) + 1e-6) {
                    fail_msg("pixel (%d, %d): the ray meets tissue at %.4f of its truth depth", i, j, f);
                }
            }
            n++;
        }
    }
    assert_true(wound > 300);
    assert_true(n > 15000);
    sim_renderer_destroy(r);
}

static void test_margin_polygon_bounds_the_truth_mask(void **state)
{
    sim_scene sc;
    assert_int_equal(sim_scene_builtin("limb-ulcer", &sc), 0);
    sc.rig.camera.width = 640;
    sc.rig.camera.height = 400;
    sc.rig.camera.fx = sc.rig.camera.fy = 700;
    sc.rig.camera.cx = 319.5;
    sc.rig.camera.cy = 199.5;
    assert_ok(sim_scene_prepare(&sc, NULL, 0));
    sim_optics o;
    sim_optics_level(0, &o);
    sim_renderer *r = sim_renderer_create(&sc, &o, NULL, 0);
    assert_ok(sim_renderer_set_pose(r, NULL));
    const sim_geom *g = sim_renderer_geom(r);
    enum { NM = 720 };
    static double m[NM][2];
    sim_margin_px(&sc, NM, m);
    long agree = 0, n = 0;
    for (int j = 0; j < 400; j++) {
        for (int i = 0; i < 640; i++) {
            /* even-odd rule; skip pixels within a pixel of the polygon */
            bool in = false, near = false;
            for (int k = 0, l = NM - 1; k < NM; l = k++) {
                double xi = m[k][0], yi = m[k][1], xj = m[l][0], yj = m[l][1];
                if ((yi > j) != (yj > j) && i < (xj - xi) * (j - yi) / (yj - yi) + xi) {
                    in = !in;
                }
                if (fabs(xi - i) < 1.0 && fabs(yi - j) < 1.0) {
                    near = true;
                }
            }
            if (near) {
                continue;
            }
            bool mask = (g->flags[(size_t)j * 640 + i] & SIM_PX_WOUND) != 0;
            agree += mask == in;
            n++;
        }
    }
    assert_true(n > 200000);
    if (agree < n - n / 2000) {
        fail_msg("the mask and the margin polygon agree on %ld of %ld pixels", agree, n);
    }
    sim_renderer_destroy(r);
}

/* ---- motion -------------------------------------------------------------------------------------- */

static void test_tremor_sequence_has_the_stated_rms(void **state)
{
    sim_motion m;
    sim_motion_init(&m, 5, 0.3, 0.1);
    double t[18];
    sim_rigid out[18];
    for (int k = 0; k < 18; k++) {
        t[k] = k * 16667.0;
    }
    sim_motion_sequence(&m, t, 18, 0.3, 0.1, out);
    double ss = 0, mean[3] = {0, 0, 0};
    for (int k = 0; k < 18; k++) {
        ss += out[k].t[0] * out[k].t[0] + out[k].t[1] * out[k].t[1] + out[k].t[2] * out[k].t[2];
        for (int a = 0; a < 3; a++) {
            mean[a] += out[k].t[a] / 18;
        }
        /* rotations: orthonormal */
        double *R = out[k].R;
        assert_near(R[0] * R[0] + R[3] * R[3] + R[6] * R[6], 1.0, 1e-12);
    }
    assert_near(sqrt(ss / 18), 0.3, 1e-9);
    assert_near(mean[0], 0, 1e-12);
    assert_near(mean[2], 0, 1e-12);
    /* a different seed moves differently */
    sim_rigid o2[18];
    sim_motion m2;
    sim_motion_init(&m2, 6, 0.3, 0.1);
    sim_motion_sequence(&m2, t, 18, 0.3, 0.1, o2);
    assert_true(fabs(o2[3].t[0] - out[3].t[0]) > 1e-6);
}

static void test_scene_motion_moves_the_image(void **state)
{
    sim_scene sc;
    assert_int_equal(sim_scene_builtin("bowl-plane", &sc), 0);
    sc.rig.camera.width = 320;
    sc.rig.camera.height = 200;
    sc.rig.camera.fx = sc.rig.camera.fy = 350;
    sc.rig.camera.cx = 159.5;
    sc.rig.camera.cy = 99.5;
    assert_ok(sim_scene_prepare(&sc, NULL, 0));
    sim_optics o;
    sim_optics_level(0, &o);
    sim_renderer *r = sim_renderer_create(&sc, &o, NULL, 0);
    assert_ok(sim_renderer_set_pose(r, NULL));
    /* the wound's image centroid, before and after moving the scene 2 mm in +x */
    double cx[2] = {0, 0};
    for (int pass = 0; pass < 2; pass++) {
        sim_rigid m;
        sim_rigid_identity(&m);
        m.t[0] = pass ? 2.0 : 0.0;
        assert_ok(sim_renderer_set_pose(r, &m));
        const sim_geom *g = sim_renderer_geom(r);
        double sx = 0;
        long n = 0;
        for (int p = 0; p < 320 * 200; p++) {
            if (g->flags[p] & SIM_PX_WOUND) {
                sx += p % 320;
                n++;
            }
        }
        cx[pass] = sx / n;
    }
    /* 2 mm at 150 mm is 350 * 2 / 150 px */
    assert_near(cx[1] - cx[0], 350.0 * 2.0 / 150.0, 0.2);
    sim_renderer_destroy(r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_level0_plane_gray_decode_equals_pixel_centre_column),
        cmocka_unit_test(test_level1_plane_decode_exact_three_sigma_from_boundaries),
        cmocka_unit_test(test_complementary_patterns_sum_to_white_plus_black),
        cmocka_unit_test(test_black_pattern_gives_black_level_and_overexposure_saturates),
        cmocka_unit_test(test_noise_variance_is_read_plus_shot_noise),
        cmocka_unit_test(test_bit_depth_scales_signal),
        cmocka_unit_test(test_projector_gamma_error_bends_the_phase_pattern),
        cmocka_unit_test(test_subsurface_sigma_maps_through_the_projector_jacobian),
        cmocka_unit_test(test_fringe_contrast_falls_as_the_gaussian_blur_predicts),
        cmocka_unit_test(test_projector_shadows_match_a_segment_test),
        cmocka_unit_test(test_truth_depth_is_the_first_hit_on_the_tissue),
        cmocka_unit_test(test_margin_polygon_bounds_the_truth_mask),
        cmocka_unit_test(test_tremor_sequence_has_the_stated_rms),
        cmocka_unit_test(test_scene_motion_moves_the_image),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
