/* pdecore/lid and pdecore/fit on analytic skins (a plane, a limb's cylinder, a quartic)
 * round a bowl-shaped wound, in the build's pde_real: the robust fit, hole filling, the
 * masks, the coverage gate, the bed's smoothing and the lid with its ring clamp, its
 * fallback to local planes and its coarse-then-fine solve. Small images (96 x 80), so
 * that it also runs on the emulated Cortex-M4F. */
#include "testkit.h"
#include "pdecore/fit.h"
#include "pdecore/lid.h"
#include "pdecore/sl.h"

#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

enum { W = 96, H = 80 };
#define CX 47.5
#define CY 39.5
#define WOUND_R 12.0   /* px: the bowl */
#define MARGIN_R 15.0  /* px: the outline, on skin beyond the bowl */
#define DEPTH 2.0      /* mm */

#if defined(PDE_REAL_FLOAT)
#define TOL_SCALE 4.0
#else
#define TOL_SCALE 1.0
#endif

typedef double (*skin_fn)(double i, double j);

static double skin_plane(double i, double j)
{
    return 150.0 + 0.02 * (i - CX) - 0.015 * (j - CY);
}

/* a limb: a cylinder of radius 40 mm about a vertical axis, 0.25 mm a pixel */
static double skin_cylinder(double i, double j)
{
    (void)j;
    double x = 0.25 * (i - CX), R = 40.0;
    return 150.0 + R - sqrt(R * R - x * x);
}

static double skin_quartic(double i, double j)
{
    double u = (i - CX) / 48.0, v = (j - CY) / 40.0;
    return 150.0 + 0.8 * u * u - 0.5 * u * v + 0.3 * v * v + 0.2 * u * u * u * u -
           0.15 * u * u * v * v + 0.1 * v * v * v;
}

static double bowl(double i, double j)
{
    double r2 = ((i - CX) * (i - CX) + (j - CY) * (j - CY)) / (WOUND_R * WOUND_R);
    return r2 < 1.0 ? DEPTH * (1.0 - r2) : 0.0;
}

typedef struct scene {
    pde_real *x, *y, *z, *sigma;
    uint8_t *raw, *mask, *gap;
    pde_real *lx, *ly, *lz;
    pde_lens lens;
    pde_real margin[2 * 40];
    skin_fn skin;
} scene;

/* stripes: an error periodic across the columns (the projector's stripes run down them) */
static void scene_make(scene *s, skin_fn skin, double stripe_mm)
{
    size_t n = (size_t)W * H;
    memset(s, 0, sizeof *s);
    s->x = malloc(n * sizeof(pde_real));
    s->y = malloc(n * sizeof(pde_real));
    s->z = malloc(n * sizeof(pde_real));
    s->sigma = malloc(n * sizeof(pde_real));
    s->lx = malloc(n * sizeof(pde_real));
    s->ly = malloc(n * sizeof(pde_real));
    s->lz = malloc(n * sizeof(pde_real));
    s->raw = malloc(n);
    s->mask = malloc(n);
    s->gap = malloc(n);
    assert_non_null(s->x);
    assert_non_null(s->y);
    assert_non_null(s->z);
    assert_non_null(s->sigma);
    assert_non_null(s->lx);
    assert_non_null(s->ly);
    assert_non_null(s->lz);
    assert_non_null(s->raw);
    assert_non_null(s->mask);
    assert_non_null(s->gap);
    s->skin = skin;
    pde_lens L = {W, H, (pde_real)600, (pde_real)600, (pde_real)CX, (pde_real)CY, {0, 0, 0, 0, 0}};
    s->lens = L;
    for (int j = 0; j < H; j++) {
        for (int i = 0; i < W; i++) {
            size_t k = (size_t)j * W + (size_t)i;
            double z = skin(i, j) + bowl(i, j) + stripe_mm * sin(2.0 * M_PI * i / 15.0);
            s->z[k] = (pde_real)z;
            s->x[k] = (pde_real)((i - CX) / 600.0 * z);
            s->y[k] = (pde_real)((j - CY) / 600.0 * z);
            s->sigma[k] = (pde_real)0.04;
            s->lx[k] = s->ly[k] = s->lz[k] = (pde_real)NAN;
        }
    }
    for (int v = 0; v < 40; v++) {
        double a = 2.0 * M_PI * v / 40.0;
        s->margin[2 * v] = (pde_real)(CX + MARGIN_R * cos(a));
        s->margin[2 * v + 1] = (pde_real)(CY + MARGIN_R * sin(a));
    }
}

static void scene_free(scene *s)
{
    free(s->x);
    free(s->y);
    free(s->z);
    free(s->sigma);
    free(s->lx);
    free(s->ly);
    free(s->lz);
    free(s->raw);
    free(s->mask);
    free(s->gap);
}

static void knock_out(scene *s, size_t k)
{
    s->x[k] = s->y[k] = s->z[k] = (pde_real)NAN;
}

static pde_lid_scan scan_of(scene *s)
{
    pde_lid_scan ls = {s->x, s->y, s->z, s->sigma, W, H, &s->lens};
    return ls;
}

static void fill(pde_lid_scan *ls, int max_px, const uint8_t *within)
{
    pde_lid_fill_info fi;
    size_t bytes = pde_lid_fill_workspace_size(W, H);
    void *work = malloc(bytes);
    int rc = pde_lid_fill_holes(ls, max_px, within, work, bytes, &fi);
    if (rc == PDE_ENOSPC) {
        free(work);
        bytes = fi.work_needed;
        work = malloc(bytes);
        rc = pde_lid_fill_holes(ls, max_px, within, work, bytes, &fi);
    }
    free(work);
    assert_ok(rc);
}

/* The whole sequence (lid.h); returns pde_lid_build's code. */
static int pipeline(scene *s, const pde_lid_params *p, pde_lid_masks *m, pde_lid_info *li)
{
    pde_lid_scan ls = scan_of(s);
    pde_lid_decoded(&ls, s->raw);
    fill(&ls, 400, NULL);
    m->mask = s->mask;
    m->gap = s->gap;
    m->width = W;
    m->height = H;
    size_t mb = pde_lid_masks_workspace_size(s->margin, 40, W, H, p);
    assert_true(mb > 0);
    void *mw = malloc(mb);
    assert_ok(pde_lid_masks_make(s->margin, 40, p, m, mw, mb));
    free(mw);
    pde_lid_coverage_info ci;
    int rc = pde_lid_coverage(s->raw, m, &ci);
    if (rc) {
        return rc;
    }
    fill(&ls, 1, s->mask);
    size_t sb = pde_lid_smooth_workspace_size(m);
    void *sw = malloc(sb);
    assert_ok(pde_lid_smooth_bed(&ls, m, 8, sw, sb));
    free(sw);
    size_t lb = pde_lid_workspace_size(m, p);
    assert_true(lb > 0);
    void *lw = malloc(lb);
    assert_non_null(lw);
    assert_int_equal(pde_lid_build(&ls, s->raw, m, p, s->lx, s->ly, s->lz, li, lw, lb - 1),
                     PDE_ENOSPC);
    rc = pde_lid_build(&ls, s->raw, m, p, s->lx, s->ly, s->lz, li, lw, lb);
    free(lw);
    return rc;
}

/* the lid against the skin over the inside: largest and RMS error, mm */
static void lid_error(const scene *s, const pde_lid_masks *m, double *maxe, double *rms)
{
    double mx = 0, ss = 0;
    size_t cnt = 0;
    for (int j = 0; j < H; j++) {
        for (int i = 0; i < W; i++) {
            size_t k = (size_t)j * W + (size_t)i;
            if (m->mask[k] != PDE_WOUND_INSIDE) {
                continue;
            }
            assert_true(isfinite((double)s->lz[k]));
            double e = (double)s->lz[k] - s->skin(i, j);
            mx = fabs(e) > mx ? fabs(e) : mx;
            ss += e * e;
            cnt++;
            /* on the pixel's ray */
            assert_near((double)s->lx[k], (i - CX) / 600.0 * (double)s->lz[k], 1e-4 * TOL_SCALE);
        }
    }
    assert_true(cnt > 400);
    *maxe = mx;
    *rms = sqrt(ss / (double)cnt);
}

/* ---- the fit ---------------------------------------------------------------------------- */

static void test_fit_recovers_a_quartic_through_outliers(void **state)
{
    (void)state;
    enum { N = 900 };
    pde_real *u = malloc(N * sizeof(pde_real)), *v = malloc(N * sizeof(pde_real));
    pde_real *z = malloc(N * sizeof(pde_real));
    void *work = malloc(pde_fit_workspace_size(N));
    int n = 0;
    for (int j = 0; j < 30; j++) {
        for (int i = 0; i < 30; i++) {
            double a = (i - 14.5) / 14.5, b = (j - 14.5) / 14.5;
            double f = 3.0 + 0.5 * a - 0.2 * b + 0.3 * a * a * b + 0.25 * a * a * a * a - 0.1 * b * b * b * b;
            u[n] = (pde_real)a;
            v[n] = (pde_real)b;
            z[n] = (pde_real)(f + ((i * 7 + j * 13) % 10 == 0 ? 5.0 : 0.0)); /* 10% outliers */
            n++;
        }
    }
    pde_fit_params p = {4, 6, (pde_real)0.001, 0};
    pde_fit_poly f;
    assert_ok(pde_fit_robust(u, v, z, n, &p, &f, work, pde_fit_workspace_size(N)));
    assert_int_equal(f.terms, 15);
    assert_int_equal(f.solves, 6);
    for (int k = 0; k < n; k += 37) {
        double a = (double)u[k], b = (double)v[k];
        double truth = 3.0 + 0.5 * a - 0.2 * b + 0.3 * a * a * b + 0.25 * a * a * a * a - 0.1 * b * b * b * b;
        assert_near((double)pde_fit_eval(&f, u[k], v[k]), truth, 1e-3 * TOL_SCALE);
    }
    assert_true(f.used < n && f.used >= n * 8 / 10);
    /* a plain (one-solve) fit is pulled by the outliers */
    pde_fit_params plain = {4, 1, 0, 0};
    pde_fit_poly g;
    assert_ok(pde_fit_robust(u, v, z, n, &plain, &g, work, pde_fit_workspace_size(N)));
    assert_true(fabs((double)pde_fit_eval(&g, 0, 0) - 3.0) > 0.2);
    /* refusals */
    assert_int_equal(pde_fit_robust(u, v, z, 10, &p, &f, work, pde_fit_workspace_size(N)), PDE_EINVAL);
    assert_int_equal(pde_fit_robust(u, v, z, n, &p, &f, work, pde_fit_workspace_size(N) - 8), PDE_ENOSPC);
    for (int k = 0; k < n; k++) {
        v[k] = u[k]; /* samples on a line */
    }
    assert_int_equal(pde_fit_robust(u, v, z, n, &plain, &f, work, pde_fit_workspace_size(N)),
                     PDE_ESINGULAR);
    free(u);
    free(v);
    free(z);
    free(work);
}

/* ---- the masks, the gate, the fill ------------------------------------------------------- */

static void test_masks_match_the_whole_image_mask(void **state)
{
    (void)state;
    scene s;
    scene_make(&s, skin_plane, 0);
    pde_lid_masks m = {s.mask, s.gap, W, H, {0, 0, 0, 0}, {0, 0, 0, 0}, {0, 0, 0, 0}, 0, 0};
    size_t mb = pde_lid_masks_workspace_size(s.margin, 40, W, H, NULL);
    void *mw = malloc(mb);
    assert_ok(pde_lid_masks_make(s.margin, 40, NULL, &m, mw, mb));
    assert_int_equal(m.gap_px, 3);
    assert_int_equal(m.ring_px, 4);
    uint8_t *ref = malloc((size_t)W * H);
    size_t rb = pde_wound_mask_workspace_size(W);
    void *rw = malloc(rb);
    assert_ok(pde_wound_margin_mask(s.margin, 40, 7, ref, W, H, W, rw, rb));
    assert_memory_equal(ref, s.mask, (size_t)W * H);
    assert_ok(pde_wound_margin_mask(s.margin, 40, 3, ref, W, H, W, rw, rb));
    assert_memory_equal(ref, s.gap, (size_t)W * H);
    /* every labelled pixel in the box; the inside's box round the circle */
    for (int j = 0; j < H; j++) {
        for (int i = 0; i < W; i++) {
            if (s.mask[(size_t)j * W + (size_t)i] != PDE_WOUND_OUTSIDE) {
                assert_true(i >= m.box.x0 && i <= m.box.x1 && j >= m.box.y0 && j <= m.box.y1);
            }
        }
    }
    assert_int_equal(m.inside.x0, 33);
    assert_int_equal(m.inside.x1, 62);
    assert_int_equal(pde_lid_masks_make(s.margin, 40, NULL, &m, mw, mb - 1), PDE_ENOSPC);
    free(ref);
    free(rw);
    free(mw);
    scene_free(&s);
}

static void test_fill_holes_small_patches_and_reports_its_need(void **state)
{
    (void)state;
    scene s;
    scene_make(&s, skin_plane, 0);
    /* a 3 x 3 highlight on skin, a 40 x 12 shadow (too large), a patch at the border */
    for (int j = 10; j < 13; j++) {
        for (int i = 10; i < 13; i++) {
            knock_out(&s, (size_t)j * W + (size_t)i);
        }
    }
    for (int j = 60; j < 72; j++) {
        for (int i = 30; i < 70; i++) {
            knock_out(&s, (size_t)j * W + (size_t)i);
        }
    }
    for (int j = 0; j < 3; j++) {
        knock_out(&s, (size_t)j * W + 90);
    }
    pde_lid_scan ls = scan_of(&s);
    size_t base = pde_lid_fill_workspace_size(W, H);
    assert_int_equal(base % PDE_ALIGN, 0);
    assert_true(base >= (size_t)13 * W * H);
    void *work = malloc(base);
    pde_lid_fill_info fi;
    assert_int_equal(pde_lid_fill_holes(&ls, 100, NULL, work, 16, &fi), PDE_ENOSPC);
    assert_int_equal(fi.work_needed, base);
    int rc = pde_lid_fill_holes(&ls, 100, NULL, work, base, &fi);
    if (rc == PDE_ENOSPC) {
        assert_true(fi.work_needed > base);
        assert_true(isnan((double)s.z[11 * W + 11])); /* nothing written */
        free(work);
        work = malloc(fi.work_needed);
        rc = pde_lid_fill_holes(&ls, 100, NULL, work, fi.work_needed, &fi);
    }
    assert_ok(rc);
    assert_int_equal(fi.filled, 9);
    assert_int_equal(fi.patches, 1);
    assert_near((double)s.z[11 * W + 11], skin_plane(11, 11), 1e-4 * TOL_SCALE);
    assert_near((double)s.x[11 * W + 11], (11 - CX) / 600.0 * skin_plane(11, 11), 1e-4 * TOL_SCALE);
    assert_near((double)s.sigma[11 * W + 11], 0.08, 1e-6);
    assert_true(isnan((double)s.z[65 * W + 50]));
    assert_true(isnan((double)s.z[1 * W + 90]));
    /* within a mask: the large one too, whatever its size, and only there */
    uint8_t *within = calloc((size_t)W * H, 1);
    for (int j = 55; j < 75; j++) {
        for (int i = 25; i < 75; i++) {
            within[(size_t)j * W + (size_t)i] = PDE_WOUND_RING;
        }
    }
    free(work);
    fill(&ls, 1, within);
    assert_near((double)s.z[65 * W + 50], skin_plane(50, 65), 1e-3 * TOL_SCALE);
    assert_true(isnan((double)s.z[1 * W + 90]));
    free(within);
    scene_free(&s);
}

static void test_coverage_refuses_an_undecoded_wound(void **state)
{
    (void)state;
    scene s;
    scene_make(&s, skin_plane, 0);
    for (int j = 0; j < H; j++) {
        for (int i = 0; i < W; i++) {
            if (hypot(i - CX, j - CY) < MARGIN_R - 1.0) {
                knock_out(&s, (size_t)j * W + (size_t)i);
            }
        }
    }
    pde_lid_masks m;
    pde_lid_info li;
    assert_int_equal(pipeline(&s, NULL, &m, &li), PDE_EEMPTY);
    pde_lid_coverage_info ci;
    assert_int_equal(pde_lid_coverage(s.raw, &m, &ci), PDE_EEMPTY);
    assert_int_equal(ci.shortfall, PDE_LID_SHORT_INSIDE);
    assert_true(ci.inside > 600 && 2 * ci.inside_decoded < ci.inside);
    assert_true(ci.ring_decoded == ci.ring);
    scene_free(&s);
}

/* ---- the lid ---------------------------------------------------------------------------- */

static void lid_case(skin_fn skin, const pde_lid_params *p, double tol_max, bool want_fit,
                     bool want_coarse)
{
    scene s;
    scene_make(&s, skin, 0);
    pde_lid_masks m;
    pde_lid_info li;
    assert_ok(pipeline(&s, p, &m, &li));
    assert_int_equal(li.skin_fit, want_fit);
    assert_int_equal(li.coarse, want_coarse);
    assert_true(li.ring_total > 300 && li.ring_valid == li.ring_total);
    assert_near((double)li.ring_sigma_mm, 0.04, 1e-6);
    /* the ring's noise, and on the skin fit also the fit's offset error (a quartic: 15
     * terms) and the gap between the lid and the fit continued (lid.h) */
    double ring_sd = 0.04 / sqrt(li.ring_valid / 9.0), want = ring_sd;
    if (li.skin_fit) {
        double fit_sd = (double)li.skin_scale_mm * sqrt(4.0 * 15 / li.skin_samples);
        want = sqrt(ring_sd * ring_sd + fit_sd * fit_sd + (double)li.lid_model_mm * (double)li.lid_model_mm);
    } else {
        assert_true(li.lid_model_mm == 0);
    }
    assert_near((double)li.lid_sd_mm, want, 1e-6 + 1e-4 * want);
    double maxe, rms;
    lid_error(&s, &m, &maxe, &rms);
    print_message("lid [%s]: max %.2e rms %.2e mm (fit %d, coarse %d, %d cycles)\n",
                  TEST_REAL_NAME, maxe, rms, li.skin_fit, li.coarse, li.cycles);
    assert_true(maxe <= tol_max * TOL_SCALE);
    /* NaN beyond the masks, within the box */
    assert_true(isnan((double)s.lz[(size_t)m.box.y0 * W + (size_t)m.box.x0]));
    scene_free(&s);
}

static void test_lid_on_a_plane_is_the_plane(void **state)
{
    (void)state;
    pde_lid_params p = {0, 0, 20, 0, 0};
    lid_case(skin_plane, &p, 2e-3, true, true);
    pde_lid_params fine = {0, 0, 20, 1, 0};
    lid_case(skin_plane, &fine, 1e-3, true, false);
}

static void test_lid_follows_a_limbs_cylinder(void **state)
{
    (void)state;
    pde_lid_params p = {0, 0, 20, 0, 0};
    lid_case(skin_cylinder, &p, 0.01, true, true);
}

static void test_lid_follows_a_quartic_skin(void **state)
{
    (void)state;
    pde_lid_params p = {0, 0, 20, 0, 0};
    lid_case(skin_quartic, &p, 0.01, true, true);
    pde_lid_params planes = {0, 0, -1, 0, 0};
    lid_case(skin_quartic, &planes, 0.02, false, true);
}

static void test_lid_bridges_missing_ring_pixels(void **state)
{
    (void)state;
    scene s;
    scene_make(&s, skin_cylinder, 0);
    /* every second ring pixel on the right undecoded (a shadow by the wall) */
    for (int j = 0; j < H; j++) {
        for (int i = 49; i < W; i++) {
            double r = hypot(i - CX, j - CY);
            if (r > MARGIN_R + 2.5 && r < MARGIN_R + 8.0 && (i + j) % 2 == 0) {
                knock_out(&s, (size_t)j * W + (size_t)i);
            }
        }
    }
    pde_lid_params p = {0, 0, 20, 0, 0};
    pde_lid_masks m;
    pde_lid_info li;
    assert_ok(pipeline(&s, &p, &m, &li));
    assert_true(li.skin_fit);
    double maxe, rms;
    lid_error(&s, &m, &maxe, &rms);
    assert_true(maxe <= 0.01 * TOL_SCALE);
    scene_free(&s);
}

static void test_an_undecoded_sector_falls_back_to_local_planes(void **state)
{
    (void)state;
    scene s;
    scene_make(&s, skin_plane, 0);
    /* the annulus beyond the ring undecoded to the right: that sector is under a quarter */
    for (int j = 0; j < H; j++) {
        for (int i = 0; i < W; i++) {
            double r = hypot(i - CX, j - CY);
            if (i > CX + 10 && fabs(j - CY) < 1.2 * (i - CX) && r > MARGIN_R + 11.0) {
                knock_out(&s, (size_t)j * W + (size_t)i);
            }
        }
    }
    pde_lid_params p = {0, 0, 30, 0, 0};
    pde_lid_masks m;
    pde_lid_info li;
    assert_ok(pipeline(&s, &p, &m, &li));
    assert_false(li.skin_fit);
    double maxe, rms;
    lid_error(&s, &m, &maxe, &rms);
    print_message("sector undecoded [%s]: max %.2e rms %.2e mm\n", TEST_REAL_NAME, maxe, rms);
    assert_true(maxe <= 2e-3 * TOL_SCALE);
    scene_free(&s);
}

static void test_the_skin_fit_averages_out_striped_noise(void **state)
{
    (void)state;
    double rms_fit, rms_planes, maxe;
    for (int pass = 0; pass < 2; pass++) {
        scene s;
        scene_make(&s, skin_cylinder, 0.1);
        /* the stripes are on the skin's decoding only: the truth is the skin itself */
        pde_lid_params p = {0, 0, pass == 0 ? 30 : -1, 0, 0};
        pde_lid_masks m;
        pde_lid_info li;
        assert_ok(pipeline(&s, &p, &m, &li));
        assert_int_equal(li.skin_fit, pass == 0);
        lid_error(&s, &m, &maxe, pass == 0 ? &rms_fit : &rms_planes);
        if (pass == 0) {
            assert_true(li.skin_scale_mm > 0.03 && li.skin_scale_mm < 0.12);
        }
        scene_free(&s);
    }
    print_message("striped skin [%s]: lid RMS %.3f mm with the fit, %.3f with local planes\n",
                  TEST_REAL_NAME, rms_fit, rms_planes);
    assert_true(rms_fit < 0.03);
    assert_true(rms_fit < 0.5 * rms_planes);
}

static void test_lid_refuses_a_ring_mostly_invalid(void **state)
{
    (void)state;
    scene s;
    scene_make(&s, skin_plane, 0);
    pde_lid_scan ls = scan_of(&s);
    pde_lid_decoded(&ls, s.raw);
    pde_lid_masks m = {s.mask, s.gap, W, H, {0, 0, 0, 0}, {0, 0, 0, 0}, {0, 0, 0, 0}, 0, 0};
    size_t mb = pde_lid_masks_workspace_size(s.margin, 40, W, H, NULL);
    void *mw = malloc(mb);
    assert_ok(pde_lid_masks_make(s.margin, 40, NULL, &m, mw, mb));
    free(mw);
    for (size_t k = 0; k < (size_t)W * H; k++) {
        if (s.mask[k] == PDE_WOUND_RING && s.gap[k] == PDE_WOUND_OUTSIDE && k % 3 != 0) {
            knock_out(&s, k);
        }
    }
    size_t lb = pde_lid_workspace_size(&m, NULL);
    void *lw = malloc(lb);
    pde_lid_info li;
    assert_int_equal(pde_lid_build(&ls, s.raw, &m, NULL, s.lx, s.ly, s.lz, &li, lw, lb), PDE_EEMPTY);
    assert_true(li.ring_valid > 0 && li.ring_valid < li.ring_total / 2);
    pde_lid_params bad = {0, 5, 0, 0, 0}; /* not the masks' gap */
    assert_int_equal(pde_lid_build(&ls, s.raw, &m, &bad, s.lx, s.ly, s.lz, &li, lw, lb), PDE_EINVAL);
    free(lw);
    scene_free(&s);
}


/* ---- the shadow's bound ------------------------------------------------------------------ */

#define PIT_R 4.0       /* mm: a round pit with vertical walls in the plane Z = 150 */
#define PIT_FLOOR 160.0 /* mm: its flat floor */

/* The pit's camera Z on pixel (i, j)'s ray (the lens of scene_make: 600 px focal length,
 * no distortion), and whether the projector at o lights it (its segment to o leaves the
 * pit through the opening: the pit is convex, nothing else occludes). */
static double pit_z(int i, int j, const double o[3], bool *lit)
{
    double xn = (i - CX) / 600.0, yn = (j - CY) / 600.0, rr = hypot(xn, yn);
    *lit = true;
    if (150.0 * rr >= PIT_R) {
        return 150.0;
    }
    double z = PIT_FLOOR * rr <= PIT_R ? PIT_FLOOR : PIT_R / rr;
    double P[3] = {xn * z, yn * z, z}, sp = (z - 150.0) / (z - o[2]);
    *lit = hypot(P[0] + sp * (o[0] - P[0]), P[1] + sp * (o[1] - P[1])) < PIT_R;
    return z;
}

/* A pit whose wall shadows its floor (projector 60 mm to the camera's right): the hole
 * filling interpolates from the rim to the lit floor, too shallow; the bound moves every
 * shadowed pixel deeper (behind the grazing ray, then halfway to the lit floor continued
 * under the wall), never below that floor, and removes most of the filled depth's deficit. A pixel undecoded for another reason
 * (not PDE_SL_SHADOW) is left as filled. */
static void test_the_shadow_bound_deepens_a_shadowed_floor(void **state)
{
    (void)state;
    scene sc;
    scene_make(&sc, skin_plane, 0);
    size_t n = (size_t)W * H;
    uint8_t *status = calloc(n, 1);
    pde_real *fz = malloc(n * sizeof *fz);
    double *tz = malloc(n * sizeof *tz);
    assert_non_null(status);
    assert_non_null(fz);
    assert_non_null(tz);
    const double o[3] = {60.0, 0.0, 0.0};
    pde_rig rig;
    memset(&rig, 0, sizeof rig);
    rig.camera = sc.lens;
    rig.projector = sc.lens;
    rig.R[0] = rig.R[4] = rig.R[8] = 1;
    rig.t[0] = (pde_real)-o[0]; /* X_p = X_c + t: the projector's centre at o */
    int shadowed = 0, other = -1;
    for (int j = 0; j < H; j++) {
        for (int i = 0; i < W; i++) {
            size_t k = (size_t)j * W + (size_t)i;
            bool lit;
            double z = pit_z(i, j, o, &lit);
            tz[k] = z;
            sc.z[k] = (pde_real)z;
            sc.x[k] = (pde_real)((i - CX) / 600.0 * z);
            sc.y[k] = (pde_real)((j - CY) / 600.0 * z);
            double rr = hypot(i - CX, j - CY) / 600.0 * 150.0;
            sc.mask[k] = rr < PIT_R + 1.0 ? PDE_WOUND_INSIDE : PDE_WOUND_OUTSIDE;
            if (!lit) {
                knock_out(&sc, k);
                status[k] = PDE_SL_SHADOW;
                shadowed++;
            }
        }
    }
    /* a lit floor pixel lost to another cause */
    other = (int)((size_t)(int)(CY + 0.5) * W + (size_t)(int)(CX - 8));
    assert_true(status[other] == PDE_SL_VALID && tz[other] == PIT_FLOOR);
    knock_out(&sc, (size_t)other);
    status[other] = PDE_SL_AMBIGUOUS;
    assert_true(shadowed > 50);
    pde_lid_scan ls = scan_of(&sc);
    pde_lid_decoded(&ls, sc.raw);
    fill(&ls, 0, sc.mask);
    memcpy(fz, sc.z, n * sizeof *fz);
    pde_lid_shadow_info si;
    assert_int_equal(pde_lid_shadow_bound(&ls, sc.raw, status, sc.mask, &rig, 200, &si), 0);
    assert_int_equal(si.shadowed, shadowed);
    assert_true(si.deepened > shadowed / 2);
    double before = 0, after = 0, after_mm3 = 0;
    for (size_t k = 0; k < n; k++) {
        if (status[k] != PDE_SL_SHADOW) {
            assert_true(sc.z[k] == fz[k] || (pde_isfinite(sc.z[k]) == 0 && pde_isfinite(fz[k]) == 0));
            continue;
        }
        assert_true(sc.z[k] >= fz[k]);
        /* never below the floor the lit side continues to */
        if (!((double)sc.z[k] <= PIT_FLOOR + 0.01 * TOL_SCALE)) {
            fail_msg("pixel %d, %d: put at %.3f, below the floor %.1f", (int)(k % W), (int)(k / W),
                     (double)sc.z[k], PIT_FLOOR);
        }
        assert_true(fabs((double)sc.x[k] / (double)sc.z[k] - ((double)(k % W) - CX) / 600.0) < 1e-4);
        before += tz[k] - (double)fz[k];
        after += tz[k] - (double)sc.z[k];
        after_mm3 += (tz[k] - (double)sc.z[k]) * tz[k] * tz[k] / (600.0 * 600.0);
    }
    /* the floor under the wall is unseen: halfway between the grazing ray and the lit floor
     * continued, the range counted */
    print_message("shadowed pit [%s]: %d px, %d deepened, %d continued, depth deficit %.1f mm "
                  "filled, %.1f mm after, unseen %.2f mm3\n", TEST_REAL_NAME, shadowed, si.deepened,
                  si.continued, before, after, (double)si.unseen_mm3);
    assert_true(si.continued > 0 && si.unseen_mm3 > 0);
    /* the volume left: within 2 sd of the range's uniform spread */
    if (!(fabs(after_mm3) <= 2 * (double)si.unseen_mm3 / sqrt(12.0))) {
        fail_msg("the shadowed volume left %.1f mm3, the range's sd %.1f mm3", after_mm3,
                 (double)si.unseen_mm3 / sqrt(12.0));
    }
    if (!(before > 0 && fabs(after) < 0.5 * before)) {
        fail_msg("the shadowed depth's deficit: %.1f mm filled, %.1f mm bounded", before, after);
    }
    /* refusals */
    assert_int_equal(pde_lid_shadow_bound(&ls, NULL, status, sc.mask, &rig, 200, NULL), PDE_EINVAL);
    assert_int_equal(pde_lid_shadow_bound(&ls, sc.raw, status, sc.mask, &rig, 0, NULL), PDE_EINVAL);
    free(status);
    free(fz);
    free(tz);
    scene_free(&sc);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fit_recovers_a_quartic_through_outliers),
        cmocka_unit_test(test_masks_match_the_whole_image_mask),
        cmocka_unit_test(test_fill_holes_small_patches_and_reports_its_need),
        cmocka_unit_test(test_coverage_refuses_an_undecoded_wound),
        cmocka_unit_test(test_lid_on_a_plane_is_the_plane),
        cmocka_unit_test(test_lid_follows_a_limbs_cylinder),
        cmocka_unit_test(test_lid_follows_a_quartic_skin),
        cmocka_unit_test(test_lid_bridges_missing_ring_pixels),
        cmocka_unit_test(test_an_undecoded_sector_falls_back_to_local_planes),
        cmocka_unit_test(test_the_skin_fit_averages_out_striped_noise),
        cmocka_unit_test(test_lid_refuses_a_ring_mostly_invalid),
        cmocka_unit_test(test_the_shadow_bound_deepens_a_shadowed_floor),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
