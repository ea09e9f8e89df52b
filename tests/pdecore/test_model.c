/* The PDE model of a measured wound: analytic wounds (a half-ellipsoid cavity in a
 * plane, a tilted asymmetric bowl, a cavity on a cylindrical limb, a shallow abrasion, a
 * bowl with a wavy margin) sampled as a pinhole camera at 150 mm sees them, one 3D point
 * per pixel; the model's area, volume, RMS and mass against the truth, the mode choice,
 * the coefficients' round trip, the RMS check itself, and bad input. */
#include "testkit.h"
#include "pdecore/model.h"
#include "pdecore/record.h"
#include "woundgen.h"

#include <stdlib.h>
#include <string.h>

/* camera focal length (px at 150 mm: 500 px is 0.3 mm per pixel) and the buffers */
#ifdef TESTKIT_MINI
#define FPX 220.0
#define WIN_MAX 6000
#define MARGIN_K 128
#define MARCH 0.25  /* mm per step down a ray before bisection */
#define QUAD 240    /* midpoint rule of the true volume, per axis */
#else
#define FPX 500.0
#define WIN_MAX 12000
#define MARGIN_K 256
#define MARCH 0.04
#define QUAD 600
#endif

/* ---- the camera ---------------------------------------------------------------------- */

typedef struct scene {
    wound what;                       /* what was rendered (rendering is skipped when the */
    int reverse, valid;               /* same wound is asked for again) */
    int x0, y0, w, h;                 /* the window of the image (the margin's box) */
    pde_real lid[3 * WIN_MAX], bed[3 * WIN_MAX];
    uint8_t mask[WIN_MAX];
    int inside;
    pde_real margin[3 * MARGIN_K];
    double area, volume;              /* truth */
} scene;

/* rendered scenes, kept: several tests look at the same wound */
#define POOL 8
static scene g_pool[POOL];
static int g_pool_next;
static pde_model g_model, g_model2;
static unsigned char g_work[1 << 20] __attribute__((aligned(16)));

static int same_wound(const wound *a, const wound *b)
{
    return a->skin == b->skin && a->bed == b->bed && a->A == b->A && a->B == b->B &&
           a->C == b->C && a->Rc == b->Rc && a->slope == b->slope && a->power == b->power &&
           a->wobble == b->wobble && a->tilt == b->tilt && a->noise == b->noise &&
           a->seed == b->seed && a->pd == b->pd && a->ps == b->ps && a->py == b->py &&
           a->pr == b->pr;
}

/* The scene of wound w (margin listed in reverse when asked), rendered once. */
static scene *render(const wound *w, int reverse)
{
    for (int i = 0; i < POOL; i++) {
        scene *s = &g_pool[i];
        if (s->valid && s->reverse == reverse && same_wound(&s->what, w)) {
            return s;
        }
    }
    scene *s = &g_pool[g_pool_next];
    g_pool_next = (g_pool_next + 1) % POOL;
    s->valid = 0;
    wound_window(w, FPX, &s->x0, &s->y0, &s->w, &s->h);
    if (s->w * s->h > WIN_MAX) {
        fail_msg("window %d x %d exceeds the buffers (%d)", s->w, s->h, WIN_MAX);
    }
    s->inside = wound_render(w, FPX, s->x0, s->y0, s->w, s->h, MARCH, s->lid, s->bed, s->mask);
    wound_margin(w, MARGIN_K, reverse, s->margin);
    s->area = true_area(w);
    s->volume = true_volume(w, QUAD);
    s->what = *w;
    s->reverse = reverse;
    s->valid = 1;
    return s;
}

static pde_model_cloud bed_of(const scene *s)
{
    return pde_model_cloud_grid(s->bed, s->w, s->h, s->mask, 2);
}

static pde_model_cloud lid_of(const scene *s)
{
    return pde_model_cloud_grid(s->lid, s->w, s->h, s->mask, 2);
}

static int fit(const scene *s, const pde_model_params *p, pde_model *m)
{
    const pde_model_cloud bed = bed_of(s), lid = lid_of(s);
    const size_t need = pde_model_workspace_size(p);
    if (need == 0 || need > sizeof g_work) {
        fail_msg("workspace %zu bytes (have %zu)", need, sizeof g_work);
    }
    return pde_model_fit(s->margin, MARGIN_K, &bed, &lid, p, g_work, need, m);
}

static void report(const char *name, const scene *s, const pde_model *m)
{
    print_message("  %s [%s]: %d samples, N %d, k %.1f, RMS %.4f mm (max %.3f), lid RMS %.4f, "
                  "margin %.4f; area %.2f (%+.3f%%), volume %.2f (%+.3f%%), solid mass vs "
                  "density x volume %+.2e, closure %.1e, cond %.1f\n",
                  name, TEST_REAL_NAME, m->bed_samples, m->N, (double)m->radial,
                  (double)m->rms_mm, (double)m->max_abs_mm, (double)m->lid_rms_mm,
                  (double)m->margin_rms_mm, (double)m->area_mm2,
                  100 * ((double)m->area_mm2 / s->area - 1), (double)m->volume_mm3,
                  100 * ((double)m->volume_mm3 / s->volume - 1),
                  (double)m->solid_mass_g / (double)m->mass_g - 1, (double)m->closure,
                  (double)m->fit_cond);
}

/* the figures every wound must meet: area, volume against the truth, mass agreement */
static void check_figures(const scene *s, const pde_model *m, double area_rel, double vol_rel,
                          double rms_max)
{
    assert_rel(m->area_mm2, s->area, area_rel, 0);
    assert_rel(m->volume_mm3, s->volume, vol_rel, 0);
    assert_true(m->rms_mm >= 0);
    if (!(m->rms_mm <= rms_max)) {
        fail_msg("reconstruction RMS %.4f mm, expected at most %.4f", (double)m->rms_mm, rms_max);
    }
    assert_rel(m->mass_g, 1.05e-3 * (double)m->volume_mm3, 1e-5, 0);
    assert_rel(m->solid_mass_g, m->mass_g, 0.005, 0);
    assert_true(m->closure < (PDE_REAL_IS_FLOAT ? 1e-5 : 1e-12));
    assert_true(m->solid_fold < 1e-3);
}

static const wound ELLIPSOID = {.skin = SKIN_PLANE, .bed = BED_ELLIPSOID, .A = 15, .B = 10,
                                .C = 5, .seed = 1};
static const wound BOWL = {.skin = SKIN_PLANE, .bed = BED_BOWL, .A = 14, .B = 9, .C = 4,
                           .slope = 0.5, .tilt = 0.35, .seed = 2};
static const wound LIMB = {.skin = SKIN_CYLINDER, .bed = BED_ELLIPSOID, .A = 15, .B = 10,
                           .C = 5, .Rc = 40, .tilt = 0.1, .seed = 3};
static const wound ABRASION = {.skin = SKIN_PLANE, .bed = BED_PLATEAU, .A = 12, .B = 8,
                               .C = 0.5, .power = 3, .seed = 4};
static const wound WAVY = {.skin = SKIN_PLANE, .bed = BED_BOWL, .A = 14, .B = 10, .C = 4,
                           .slope = 0.3, .wobble = 0.12, .tilt = 0.2, .seed = 5};

/* ---- tests --------------------------------------------------------------------------- */

static void test_half_ellipsoid_in_a_plane_gives_pi_ab_and_two_thirds_pi_abc(void **state)
{
    (void)state;
    scene *sc = render(&ELLIPSOID, 0);
    assert_ok(fit(sc, NULL, &g_model));
    report("half-ellipsoid 15x10x5", sc, &g_model);
    check_figures(sc, &g_model, 0.01, 0.02, 0.08);
    /* vertical walls at the margin: the fit picks the radial profile rho = 1 - u^2 */
    assert_float_equal(g_model.radial, 1.0, 1e-6);
    assert_true(g_model.bed_samples == sc->inside);
    /* the centre of a symmetric bowl is its deepest point, on the camera's axis */
    assert_near(g_model.bed_centre[0], 0, 0.1);
    assert_near(g_model.bed_centre[1], 0, 0.1);
    assert_near(g_model.bed_centre[2], WOUND_DIST + 5, 0.1);
    assert_near(g_model.axis[2], -1, 1e-6);
    /* an elliptical margin is one mode in the normalised angle: N = 2 suffices (what is
     * left is the margin polygon's own, 0.002 mm with 128 vertices) */
    assert_int_equal(g_model.N, 2);
    assert_true(g_model.margin_trunc_mm[2] < 0.005);
}

static void test_margin_orientation_does_not_change_the_model(void **state)
{
    (void)state;
    scene *sc = render(&BOWL, 0);
    scene *sc2 = render(&BOWL, 1);
    assert_ok(fit(sc, NULL, &g_model));
    assert_ok(fit(sc2, NULL, &g_model2));
    assert_int_equal(g_model.N, g_model2.N);
    assert_rel(g_model2.area_mm2, g_model.area_mm2, 1e-5, 0);
    assert_rel(g_model2.volume_mm3, g_model.volume_mm3, 1e-5, 0);
    assert_near(g_model2.rms_mm, g_model.rms_mm, 1e-4);
    for (int c = 0; c < 3; c++) {
        assert_near(g_model2.axis[c], g_model.axis[c], 1e-6);
    }
}

static void test_tilted_asymmetric_bowl_is_fitted_within_tolerance(void **state)
{
    (void)state;
    scene *sc = render(&BOWL, 0);
    assert_ok(fit(sc, NULL, &g_model));
    report("tilted asymmetric bowl", sc, &g_model);
    check_figures(sc, &g_model, 0.01, 0.02, 0.03);
    /* the axis is the skin's normal, 0.35 rad from the camera's */
    assert_near(acos(-(double)g_model.axis[2]), 0.35, 1e-4);
    /* the centre is the margin's area centroid (on the camera's axis); the volume
     * centroid would sit on the deep side (+s, camera +x) */
    assert_near(g_model.bed_centre[0], 0, 0.05);
    assert_int_equal(g_model.centre_used, PDE_MODEL_CENTRE_AREA);
    pde_model_params p;
    pde_model_params_default(&p);
    p.centre = PDE_MODEL_CENTRE_VOLUME;
    assert_ok(fit(sc, &p, &g_model2));
    assert_int_equal(g_model2.centre_used, PDE_MODEL_CENTRE_VOLUME);
    assert_true(g_model2.bed_centre[0] > 0.5);
    assert_rel(g_model2.volume_mm3, g_model.volume_mm3, 1e-3, 0);
    p.centre = PDE_MODEL_CENTRE_DEEPEST;
    assert_ok(fit(sc, &p, &g_model2));
    assert_int_equal(g_model2.centre_used, PDE_MODEL_CENTRE_DEEPEST);
    assert_true(g_model2.bed_centre[0] > 1);
    assert_rel(g_model2.volume_mm3, g_model.volume_mm3, 1e-3, 0);
}

static void test_cavity_on_a_limb_has_the_curved_lid_and_its_volume(void **state)
{
    (void)state;
    scene *sc = render(&LIMB, 0);
    assert_ok(fit(sc, NULL, &g_model));
    report("cavity on a 40 mm limb", sc, &g_model);
    /* the truth: pi A B on the developable skin, 2 pi ABC / 3 - pi A B C^2 / (4 Rc) */
    check_figures(sc, &g_model, 0.01, 0.02, 0.08);
    assert_true(g_model.lid_rms_mm < 0.02);
    /* depth x area (2 pi ABC / 3 here) would overstate it by 3C / (8 Rc) = 4.7%: the
     * model does not */
    const double flat = 2 * M_PI * 15 * 10 * 5 / 3.0;
    assert_true(g_model.volume_mm3 < flat * (1 - 0.04));
}

static void test_shallow_abrasion_volume_is_within_0_05_mm_times_area(void **state)
{
    (void)state;
    scene *sc = render(&ABRASION, 0);
    assert_ok(fit(sc, NULL, &g_model));
    report("0.5 mm abrasion", sc, &g_model);
    check_figures(sc, &g_model, 0.01, 0.03, 0.03);
    assert_near(g_model.volume_mm3, sc->volume, 0.05 * sc->area);
}

/* in the angle of the margin's normalised inertia ellipse an elliptical margin is one
 * Fourier mode, however elongated: a 30 x 6 mm ulcer needs no more modes than a circle */
static void test_elongated_elliptical_margin_needs_one_mode(void **state)
{
    (void)state;
    const wound w = {.skin = SKIN_PLANE, .bed = BED_BOWL, .A = 30, .B = 6, .C = 3,
                     .slope = 0.2, .tilt = 0.15, .seed = 7};
    scene *sc = render(&w, 0);
    assert_ok(fit(sc, NULL, &g_model));
    report("elongated 30x6x3 bowl", sc, &g_model);
    check_figures(sc, &g_model, 0.002, 0.01, 0.02);
    assert_int_equal(g_model.N, 2);
    /* (what is left is the 256-gon's own: chords 0.7 mm long where it turns in 1.2 mm) */
    assert_true(g_model.margin_trunc_mm[2] < 0.01);
    /* the frame's e1 is the long axis (camera x), the scales its aspect: sqrt(30 / 6) */
    assert_near(fabs((double)g_model.e1[0]), 1, 1e-3);
    assert_rel(g_model.kb / g_model.ka, 5, 0.02, 0);
}

/* a deeper pocket off the middle of a bowl (a shape no coordinate choice makes simple):
 * more modes, the figures within tolerance, and the RMS at one patch's radial limit (two
 * free rings per mode: 0.11 mm, under the 0.2 mm a record must keep; centred on the
 * deepest samples 0.08) */
static void test_bowl_with_an_off_centre_pocket_takes_more_modes(void **state)
{
    (void)state;
    const wound w = {.skin = SKIN_PLANE, .bed = BED_BOWL, .A = 15, .B = 11, .C = 2.5,
                     .wobble = 0.06, .tilt = 0.25, .seed = 9, .pd = 3.0, .ps = 6.0,
                     .py = -3.0, .pr = 3.5};
    scene *sc = render(&w, 0);
    assert_ok(fit(sc, NULL, &g_model));
    report("bowl with a pocket", sc, &g_model);
    check_figures(sc, &g_model, 0.01, 0.02, 0.15);
    assert_true(g_model.N >= 4);
    /* the deepest samples are in the pocket: the volume centroid is pulled towards it */
    pde_model_params p;
    pde_model_params_default(&p);
    p.centre = PDE_MODEL_CENTRE_DEEPEST;
    assert_ok(fit(sc, &p, &g_model2));
    assert_true(g_model2.bed_centre[0] > 3);
    report("bowl with a pocket, deepest centre", sc, &g_model2);
    check_figures(sc, &g_model2, 0.01, 0.02, 0.1);
    assert_true(g_model2.rms_mm < g_model.rms_mm);
}

/* a traced outline that zig-zags (0.2 mm of independent jitter across the margin on
 * every vertex, 0.4 to 0.7 mm apart) is accepted: the model's margin keeps the polygon's
 * area (the resampling preserves the area swept per ray), and N goes up to follow it */
static void test_jittered_outline_keeps_the_polygon_area(void **state)
{
    (void)state;
    scene *sc = render(&ELLIPSOID, 0);
    static pde_real jit[3 * MARGIN_K];
    unsigned st = 11;
    const wound *w = &ELLIPSOID;
    for (int k = 0; k < MARGIN_K; k++) {
        const double phi = 2 * M_PI * k / MARGIN_K, dr = 0.2 * gauss(&st);
        const double nx = cos(phi) / w->A, ny = sin(phi) / w->B, nn = hypot(nx, ny);
        const double pw[3] = {w->A * cos(phi) + dr * nx / nn, w->B * sin(phi) + dr * ny / nn, 0};
        double pc[3];
        w2c(w, pw, pc);
        for (int c = 0; c < 3; c++) {
            jit[3 * k + c] = (pde_real)pc[c];
        }
    }
    /* the polygon's area (the skin is the plane z = DIST here) */
    double a2 = 0;
    for (int k = 0; k < MARGIN_K; k++) {
        const int k1 = (k + 1) % MARGIN_K;
        a2 += (double)jit[3 * k] * (double)jit[3 * k1 + 1] - (double)jit[3 * k1] * (double)jit[3 * k + 1];
    }
    const double poly = fabs(a2) / 2;
    const pde_model_cloud bed = bed_of(sc), lid = lid_of(sc);
    assert_ok(pde_model_fit(jit, MARGIN_K, &bed, &lid, NULL, g_work, sizeof g_work, &g_model));
    print_message("  jittered outline [%s]: N %d, margin %.3f mm, area %.2f (polygon %.2f), RMS "
                  "%.4f\n", TEST_REAL_NAME, g_model.N, (double)g_model.margin_rms_mm,
                  (double)g_model.area_mm2, poly, (double)g_model.rms_mm);
    assert_rel(g_model.area_mm2, poly, 5e-4, 0);
    assert_rel(g_model.volume_mm3, sc->volume, 0.01, 0);
    assert_true(g_model.N > 2);
}

/* no depth at all: a model, zero volume, zero mass, no error */
static void test_flat_wound_has_zero_volume_and_mass(void **state)
{
    (void)state;
    const wound w = {.skin = SKIN_PLANE, .bed = BED_BOWL, .A = 12, .B = 8, .C = 0,
                     .tilt = 0.1, .seed = 8};
    scene *sc = render(&w, 0);
    assert_ok(fit(sc, NULL, &g_model));
    assert_near(g_model.volume_mm3, 0, 1e-3 * sc->area);
    assert_near(g_model.solid_mass_g, 0, 1e-6 * sc->area);
    assert_rel(g_model.area_mm2, sc->area, 0.002, 0);
    assert_true(g_model.rms_mm < 1e-3);
    assert_int_equal(g_model.centre_used, PDE_MODEL_CENTRE_AREA);
}

static void test_mode_choice_takes_the_smallest_n_meeting_the_rule(void **state)
{
    (void)state;
    scene *sc = render(&WAVY, 0);
    pde_model_params p;
    pde_model_params_default(&p);
    assert_ok(fit(sc, &p, &g_model));
    report("wavy bowl", sc, &g_model);
    check_figures(sc, &g_model, 0.01, 0.02, 0.03);
    const pde_real *r = g_model.fit_rms_mm, *mt = g_model.margin_trunc_mm;
    double best = 1e30;
    for (int n = p.n_min; n <= p.n_max; n++) {
        assert_true(r[n] >= 0);
        best = fmin(best, (double)r[n]);
        if (n > p.n_min) { /* nested least squares: never worse with more modes */
            assert_true(r[n] <= r[n - 1] * (1 + 1e-4) + 1e-6);
            assert_true(mt[n] <= mt[n - 1] * (1 + 1e-4) + 1e-6);
        }
    }
    const int N = g_model.N;
    const double good = fmax(1.05 * best, (double)p.rms_abs_mm);
    assert_true(r[N] <= good + 1e-9 && mt[N] <= 0.05);
    for (int n = p.n_min; n < N; n++) {
        assert_false(r[n] <= good && mt[n] <= 0.05);
    }
    /* a three-lobed margin needs more than an ellipse's one mode: 2 and 4 at least */
    assert_true(N >= 4);
    /* without the absolute floor, the rule chases the last 5% */
    p.rms_abs_mm = 0;
    assert_ok(fit(sc, &p, &g_model2));
    assert_true(g_model2.N >= N);
    assert_true(g_model2.fit_rms_mm[g_model2.N] <= 1.05 * best + 1e-9);
    pde_model_params_default(&p);
    /* loose tolerances: the smallest N there is */
    p.rms_abs_mm = 1;
    p.margin_tol_mm = 10;
    assert_ok(fit(sc, &p, &g_model2));
    assert_int_equal(g_model2.N, p.n_min);
    assert_true(g_model2.rms_mm > g_model.rms_mm);
}

static void test_noise_sets_the_rms_floor(void **state)
{
    (void)state;
    wound w = WAVY;
    w.noise = 0.05;
    scene *sc = render(&w, 0);
    assert_ok(fit(sc, NULL, &g_model));
    report("wavy bowl, 0.05 mm noise", sc, &g_model);
    check_figures(sc, &g_model, 0.01, 0.02, 0.07);
    /* along rays 0.2 rad off the axis: the axial RMS is about the noise */
    assert_true(g_model.rms_mm > 0.04 && g_model.rms_mm < 0.065);
}

/* coefficients to a record and back: exported, quantised to 0.01 mm as a record stores
 * them, rebuilt: the bed within 0.2 mm RMS of the measured bed, the figures kept */
static void test_bed_rebuilt_from_quantised_coefficients_is_within_0_2_mm(void **state)
{
    (void)state;
    wound w = WAVY;
    w.noise = 0.05;
    scene *sc = render(&w, 0);
    assert_ok(fit(sc, NULL, &g_model));
    const int N = g_model.N, n = PDE_MODEL_COEFS(N);
    static pde_real cb[PDE_MODEL_COEFS(PDE_BW_MAX_N)], cl[PDE_MODEL_COEFS(PDE_BW_MAX_N)];
    assert_int_equal(pde_model_patch_export(&g_model.bed, cb, n - 1), PDE_ENOSPC);
    assert_ok(pde_model_patch_export(&g_model.bed, cb, n));
    assert_ok(pde_model_patch_export(&g_model.lid, cl, n));
    for (int i = 0; i < n; i++) {
        const double qb = round((double)cb[i] / 0.01) * 0.01, ql = round((double)cl[i] / 0.01) * 0.01;
        if (fabs(qb - (double)cb[i]) > 0.005 + 1e-6) { /* (a loop, not a max: aarch64 gcc 12 */
            fail_msg("coefficient %d quantised by %g", i, qb - (double)cb[i]); /* ICEs on it) */
        }
        cb[i] = (pde_real)qb;
        cl[i] = (pde_real)ql;
    }
    pde_bw_patch bed, lid;
    assert_ok(pde_model_patch_import(&bed, g_model.a, N, cb));
    assert_ok(pde_model_patch_import(&lid, g_model.a, N, cl));
    const pde_model_cloud cloud = bed_of(sc);
    pde_model_rms_info ri;
    assert_ok(pde_model_rms(&bed, &cloud, 0, g_work, sizeof g_work, &ri));
    print_message("  rebuilt bed [%s]: N %d, %d reals a patch, RMS %.4f mm over %d samples "
                  "(fitted %.4f), %d outside, %d unconverged\n", TEST_REAL_NAME, N, n,
                  (double)ri.rms_mm, ri.samples, (double)g_model.rms_mm, ri.outside,
                  ri.unconverged);
    assert_true(ri.rms_mm < 0.2);
    assert_near(ri.rms_mm, g_model.rms_mm, 0.01);
    assert_true(ri.samples + ri.outside >= sc->inside * 99 / 100);
    /* the same check from an encoded record (pde_record_bed_rms, in caller memory) */
    {
        pde_record rec;
        memset(&rec, 0, sizeof rec);
        rec.n_patches = 2;
        const pde_real *co[2] = {cb, cl};
        for (int k = 0; k < 2; k++) {
            rec.patch[k].n_modes = N;
            rec.patch[k].conditions = PDE_BW_POSITIONAL;
            rec.patch[k].origin_mask = PDE_MODEL_ORIGIN_MASK;
            rec.patch[k].a = g_model.a;
            rec.patch[k].s = g_model.s;
            rec.patch[k].t = g_model.t;
            rec.patch[k].coef = co[k];
        }
        static uint8_t buf[2048];
        size_t len = 0;
        assert_ok(pde_record_encode(&rec, buf, sizeof buf, &len));
        size_t need = pde_record_bed_rms_workspace_size(buf, len);
        assert_true(need > 0 && need <= sizeof g_work);
        pde_model_rms_info rr;
        assert_int_equal(pde_record_bed_rms(buf, len, &cloud, 0, g_work, need - 1, &rr), PDE_ENOSPC);
        assert_ok(pde_record_bed_rms(buf, len, &cloud, 0, g_work, need, &rr));
        assert_near(rr.rms_mm, ri.rms_mm, 0.005);
        buf[len / 2] ^= 0x10; /* a corrupt record */
        assert_int_equal(pde_record_bed_rms_workspace_size(buf, len), 0);
        assert_int_equal(pde_record_bed_rms(buf, len, &cloud, 0, g_work, need, &rr), PDE_ECORRUPT);
    }
    /* area and volume of the rebuilt pair, its solid mass */
    pde_bw_props pr;
    const pde_bw_patch *set[2] = {&lid, &bed};
    const int orient[2] = {-1, 1};
    assert_ok(pde_bw_properties(set, orient, 2, 16, 4 * N + 8, &pr));
    assert_rel(pr.volume, g_model.volume_mm3, 0.005, 0);
    pde_real mass, fold;
    assert_true(pde_model_solid_workspace_size(8, 32, 4) <= sizeof g_work);
    assert_ok(pde_model_solid_mass(&lid, &bed, 8, 32, 4, 1.05, g_work, sizeof g_work, &mass, &fold));
    assert_rel(mass, 1.05e-3 * (double)pr.volume, 0.005, 0);
    /* the layout: mode 0's c_0 is the patch's value at u = 1/2 (a position) */
    for (int c = 0; c < 3; c++) {
        assert_near(cb[c], g_model.bed.coef[0][0][c], 0.005 + 1e-4);
        assert_near(cb[12 + c], g_model.bed.coef[1][0][c], 0.005 + 1e-4);
        assert_near(cb[12 + 12 + c], g_model.bed.coef[1][4][c], 0.005 + 1e-4);
    }
}

/* the RMS check on points of a patch itself: zero but for the tables' interpolation */
static void test_rms_of_a_patch_against_its_own_points_is_zero(void **state)
{
    (void)state;
    scene *sc = render(&LIMB, 0);
    assert_ok(fit(sc, NULL, &g_model));
    static pde_real pts[3 * 40 * 64];
    int n = 0;
    for (int i = 0; i < 40; i++) {
        for (int j = 0; j < 64; j++) {
            pde_bw_point pt;
            /* u in (0, 1): away from the collapsed centre, where v means nothing */
            assert_ok(pde_bw_eval(&g_model.bed, (pde_real)((i + 0.5) / 40.5),
                                  (pde_real)(2 * M_PI * (j + 0.3) / 64), &pt));
            for (int c = 0; c < 3; c++) {
                pts[3 * n + c] = pt.X[c];
            }
            n++;
        }
    }
    const pde_model_cloud cl = pde_model_cloud_list(pts, n);
    pde_model_rms_info ri;
    assert_ok(pde_model_rms(&g_model.bed, &cl, 0, g_work, sizeof g_work, &ri));
    print_message("  own points [%s]: RMS %.2e mm, max %.2e, %d samples, %d outside, %d "
                  "unconverged\n", TEST_REAL_NAME, (double)ri.rms_mm, (double)ri.max_abs_mm,
                  ri.samples, ri.outside, ri.unconverged);
    assert_int_equal(ri.samples, n);
    assert_int_equal(ri.unconverged, 0);
    assert_true(ri.max_abs_mm < (PDE_REAL_IS_FLOAT ? 2e-3 : 1e-5));
    /* lifted 0.3 mm along the axis: the mean says so */
    for (int k = 0; k < n; k++) {
        for (int c = 0; c < 3; c++) {
            pts[3 * k + c] += (pde_real)0.3 * g_model.axis[c];
        }
    }
    assert_ok(pde_model_rms(&g_model.bed, &cl, 0, g_work, sizeof g_work, &ri));
    /* (the check's axis is the patch's own, within about 1e-3 rad of the model's) */
    assert_near(ri.mean_mm, 0.3, 3e-3);
    assert_near(ri.rms_mm, 0.3, 3e-3);
}

/* invalid pixels (NaN) are skipped, uniform sigma changes nothing, a list of the same
 * points is the same as the grid */
static void test_invalid_pixels_sigma_and_lists_are_handled(void **state)
{
    (void)state;
    scene *sc = render(&BOWL, 0);
    assert_ok(fit(sc, NULL, &g_model));
    /* every 7th pixel invalid */
    static pde_real bed2[3 * WIN_MAX], sig[WIN_MAX], list[3 * WIN_MAX];
    memcpy(bed2, sc->bed, sizeof bed2);
    int nan_inside = 0, nl = 0;
    for (int o = 0; o < sc->w * sc->h; o++) {
        sig[o] = (pde_real)0.1;
        if (sc->mask[o] == 2) {
            for (int c = 0; c < 3; c++) {
                list[3 * nl + c] = sc->bed[3 * o + c];
            }
            nl++;
        }
        if (o % 7 == 3 && sc->mask[o] == 2) {
            bed2[3 * o + 1] = (pde_real)NAN;
            nan_inside++;
        }
    }
    const pde_model_cloud lid = lid_of(sc);
    pde_model_cloud bed = pde_model_cloud_grid(bed2, sc->w, sc->h, sc->mask, 2);
    const size_t need = pde_model_workspace_size(NULL);
    assert_ok(pde_model_fit(sc->margin, MARGIN_K, &bed, &lid, NULL, g_work, need, &g_model2));
    assert_int_equal(g_model2.bed_samples, sc->inside - nan_inside);
    assert_rel(g_model2.volume_mm3, g_model.volume_mm3, 2e-3, 0);
    /* uniform sigma: the same weights up to a factor */
    bed = bed_of(sc);
    bed.sigma = sig;
    bed.sigma_stride = sc->w;
    assert_ok(pde_model_fit(sc->margin, MARGIN_K, &bed, &lid, NULL, g_work, need, &g_model2));
    assert_int_equal(g_model2.N, g_model.N);
    assert_rel(g_model2.volume_mm3, g_model.volume_mm3, PDE_REAL_IS_FLOAT ? 1e-4 : 1e-9, 0);
    /* the inside pixels as a list: the same samples in the same order */
    bed = pde_model_cloud_list(list, nl);
    assert_ok(pde_model_fit(sc->margin, MARGIN_K, &bed, &lid, NULL, g_work, need, &g_model2));
    assert_rel(g_model2.volume_mm3, g_model.volume_mm3, PDE_REAL_IS_FLOAT ? 1e-5 : 1e-12, 0);
    assert_near(g_model2.rms_mm, g_model.rms_mm, 1e-6);
}

static void test_solid_mass_agrees_with_density_times_volume(void **state)
{
    (void)state;
    const wound *ws[3] = {&ELLIPSOID, &LIMB, &WAVY};
    for (int k = 0; k < 3; k++) {
        scene *sc = render(ws[k], 0);
        pde_model_params p;
        pde_model_params_default(&p);
        p.density_g_cm3 = (pde_real)1.1;
        assert_ok(fit(sc, &p, &g_model));
        assert_rel(g_model.mass_g, 1.1e-3 * (double)g_model.volume_mm3, 1e-5, 0);
        assert_rel(g_model.solid_mass_g, g_model.mass_g, 0.005, 0);
#ifndef TESTKIT_MINI
        /* a finer solid grid: closer still (fourth order in the face sampling) */
        pde_real fine, fold;
        assert_true(pde_model_solid_workspace_size(16, 64, 8) <= sizeof g_work);
        assert_ok(pde_model_solid_mass(&g_model.lid, &g_model.bed, 16, 64, 8, (pde_real)1.1,
                                       g_work, sizeof g_work, &fine, &fold));
        print_message("  solid mass [%s] wound %d: 8x32x4 %+.2e, 16x64x8 %+.2e of density x "
                      "volume\n", TEST_REAL_NAME, k, (double)g_model.solid_mass_g /
                      (double)g_model.mass_g - 1, (double)fine / (double)g_model.mass_g - 1);
        assert_true(fabs((double)fine / (double)g_model.mass_g - 1) <
                    fabs((double)g_model.solid_mass_g / (double)g_model.mass_g - 1) + 1e-6);
        assert_rel(fine, g_model.mass_g, 2e-4, 0);
#endif
    }
}

static void test_bad_inputs_get_their_codes(void **state)
{
    (void)state;
    scene *sc = render(&ELLIPSOID, 0);
    const pde_model_cloud bed = bed_of(sc), lid = lid_of(sc);
    const size_t need = pde_model_workspace_size(NULL);
    assert_true(need > 0 && need <= sizeof g_work);
    pde_model *m = &g_model;
    memset(m, 0xA5, sizeof *m);
    static pde_model pattern;
    memset(&pattern, 0xA5, sizeof pattern);
    const pde_real *mg = sc->margin;
    assert_int_equal(pde_model_fit(NULL, MARGIN_K, &bed, &lid, NULL, g_work, need, m), PDE_EINVAL);
    assert_int_equal(pde_model_fit(mg, 2, &bed, &lid, NULL, g_work, need, m), PDE_EINVAL);
    assert_int_equal(pde_model_fit(mg, MARGIN_K, NULL, &lid, NULL, g_work, need, m), PDE_EINVAL);
    assert_int_equal(pde_model_fit(mg, MARGIN_K, &bed, &lid, NULL, g_work, need - 64, m), PDE_ENOSPC);
    assert_int_equal(pde_model_fit(mg, MARGIN_K, &bed, &lid, NULL, NULL, need, m), PDE_ENOSPC);
    /* NaN in the margin */
    static pde_real bad[3 * MARGIN_K];
    memcpy(bad, mg, sizeof bad);
    bad[3 * 5 + 1] = (pde_real)NAN;
    assert_int_equal(pde_model_fit(bad, MARGIN_K, &bed, &lid, NULL, g_work, need, m), PDE_EDOM);
    /* a degenerate margin: every vertex on a line */
    for (int k = 0; k < MARGIN_K; k++) {
        bad[3 * k] = (pde_real)(k % 50);
        bad[3 * k + 1] = (pde_real)(2 * (k % 50));
        bad[3 * k + 2] = (pde_real)150;
    }
    assert_int_equal(pde_model_fit(bad, MARGIN_K, &bed, &lid, NULL, g_work, need, m), PDE_EDEGEN);
    /* a margin not star-shaped about any centre it could take: a C, an annular sector of
     * 270 degrees, whose centroids lie in its hole */
    for (int k = 0; k < MARGIN_K; k++) {
        const int h = MARGIN_K / 2;
        const double a = 0.25 * M_PI + 1.5 * M_PI * (k < h ? (double)k / (h - 1) : (double)(MARGIN_K - 1 - k) / (h - 1));
        const double rr = k < h ? 12 : 7;
        bad[3 * k] = (pde_real)(rr * cos(a));
        bad[3 * k + 1] = (pde_real)(rr * sin(a));
        bad[3 * k + 2] = (pde_real)150;
    }
    assert_int_equal(pde_model_fit(bad, MARGIN_K, &bed, &lid, NULL, g_work, need, m), PDE_EUNSUP);
    /* too few bed samples inside: a mask with 20 pixels */
    static uint8_t few[WIN_MAX];
    memset(few, 0, sizeof few);
    int c20 = 0;
    for (int o = 0; o < sc->w * sc->h && c20 < 20; o++) {
        if (sc->mask[o] == 2) {
            few[o] = 2;
            c20++;
        }
    }
    pde_model_cloud b2 = bed;
    b2.mask = few;
    assert_int_equal(pde_model_fit(mg, MARGIN_K, &b2, &lid, NULL, g_work, need, m), PDE_EEMPTY);
    /* every bed sample invalid */
    static pde_real nanbed[3 * WIN_MAX];
    for (int i = 0; i < 3 * WIN_MAX; i++) {
        nanbed[i] = (pde_real)NAN;
    }
    b2 = pde_model_cloud_grid(nanbed, sc->w, sc->h, sc->mask, 2);
    assert_int_equal(pde_model_fit(mg, MARGIN_K, &b2, &lid, NULL, g_work, need, m), PDE_EEMPTY);
    /* bad sigma */
    static pde_real sig[WIN_MAX];
    for (int i = 0; i < WIN_MAX; i++) {
        sig[i] = (pde_real)0.1;
    }
    b2 = bed;
    b2.sigma = sig;
    b2.sigma_stride = sc->w;
    for (int o = 0; o < sc->w * sc->h; o++) {
        if (sc->mask[o] == 2) {
            sig[o] = (pde_real)-1;
            break;
        }
    }
    assert_int_equal(pde_model_fit(mg, MARGIN_K, &b2, &lid, NULL, g_work, need, m), PDE_EINVAL);
    for (int o = 0; o < sc->w * sc->h; o++) {
        if (sc->mask[o] == 2) {
            sig[o] = (pde_real)NAN;
            break;
        }
    }
    assert_int_equal(pde_model_fit(mg, MARGIN_K, &b2, &lid, NULL, g_work, need, m), PDE_EDOM);
    /* parameters */
    pde_model_params p;
    pde_model_params_default(&p);
    p.n_max = 17;
    assert_int_equal(pde_model_workspace_size(&p), 0);
    assert_int_equal(pde_model_fit(mg, MARGIN_K, &bed, &lid, &p, g_work, need, m), PDE_EINVAL);
    pde_model_params_default(&p);
    p.a = 2; /* a N = 20 > 10 */
    assert_int_equal(pde_model_fit(mg, MARGIN_K, &bed, &lid, &p, g_work, need, m), PDE_EINVAL);
    pde_model_params_default(&p);
    p.s = p.t;
    assert_int_equal(pde_model_fit(mg, MARGIN_K, &bed, &lid, &p, g_work, need, m), PDE_EINVAL);
    pde_model_params_default(&p);
    p.radial = (pde_real)0.5 * (pde_real)-1;
    assert_int_equal(pde_model_fit(mg, MARGIN_K, &bed, &lid, &p, g_work, need, m), PDE_EINVAL);
    pde_model_params_default(&p);
    p.density_g_cm3 = (pde_real)NAN;
    assert_int_equal(pde_model_fit(mg, MARGIN_K, &bed, &lid, &p, g_work, need, m), PDE_EDOM);
    pde_model_params_default(&p);
    p.fit_points = 10;
    assert_int_equal(pde_model_fit(mg, MARGIN_K, &bed, &lid, &p, g_work, need, m), PDE_EINVAL);
    /* on every error the model was left alone */
    assert_memory_equal(m, &pattern, sizeof pattern);
    /* the other entry points */
    pde_bw_patch patch;
    static pde_real coef[PDE_MODEL_COEFS(PDE_BW_MAX_N)];
    assert_int_equal(pde_model_patch_export(NULL, coef, 1000), PDE_EINVAL);
    assert_int_equal(pde_model_patch_import(&patch, 1, 0, coef), PDE_EINVAL);
    assert_int_equal(pde_model_patch_import(&patch, 1, 17, coef), PDE_EINVAL);
    coef[0] = (pde_real)NAN;
    assert_int_equal(pde_model_patch_import(&patch, (pde_real)0.5, 4, coef), PDE_EDOM);
    assert_int_equal(pde_model_rms_workspace_size(0), 0);
    assert_int_equal(pde_model_solid_workspace_size(3, 32, 4), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_half_ellipsoid_in_a_plane_gives_pi_ab_and_two_thirds_pi_abc),
        cmocka_unit_test(test_margin_orientation_does_not_change_the_model),
        cmocka_unit_test(test_tilted_asymmetric_bowl_is_fitted_within_tolerance),
        cmocka_unit_test(test_cavity_on_a_limb_has_the_curved_lid_and_its_volume),
        cmocka_unit_test(test_shallow_abrasion_volume_is_within_0_05_mm_times_area),
        cmocka_unit_test(test_elongated_elliptical_margin_needs_one_mode),
        cmocka_unit_test(test_bowl_with_an_off_centre_pocket_takes_more_modes),
        cmocka_unit_test(test_jittered_outline_keeps_the_polygon_area),
        cmocka_unit_test(test_flat_wound_has_zero_volume_and_mass),
        cmocka_unit_test(test_mode_choice_takes_the_smallest_n_meeting_the_rule),
        cmocka_unit_test(test_noise_sets_the_rms_floor),
        cmocka_unit_test(test_bed_rebuilt_from_quantised_coefficients_is_within_0_2_mm),
        cmocka_unit_test(test_rms_of_a_patch_against_its_own_points_is_zero),
        cmocka_unit_test(test_invalid_pixels_sigma_and_lists_are_handled),
        cmocka_unit_test(test_solid_mass_agrees_with_density_times_volume),
        cmocka_unit_test(test_bad_inputs_get_their_codes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
