/*
 * The real-camera realism level of host-sim (level 4, "real") and its knobs, each
 * tested for doing what it says; tremor per unit time; and that levels 0-3 render
 * bit-identical frames to the renderer before the real level was added (the hashes
 * below were taken from that renderer, on this platform's libm).
 */
#include "testkit.h"

#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "hal/backend.h"
#include "hal/capture.h"
#include "sim/cli.h"
#include "sim/render.h"
#include "sim/rng.h"
#include "sim/scene.h"
#include "sim/simhal.h"

static char g_err[1 << 12];

/* woundsim in-process; its error line lands in g_err (standard output is discarded) */
static int run(const char *first, ...)
{
    const char *args[64] = {"woundsim"};
    int n = 1;
    va_list ap;
    va_start(ap, first);
    for (const char *a = first; a != NULL && n < 63; a = va_arg(ap, const char *)) {
        args[n++] = a;
    }
    va_end(ap);
    args[n] = NULL;
    FILE *sink = fopen("/dev/null", "w"), *errs = tmpfile();
    assert_non_null(sink);
    assert_non_null(errs);
    int rc = woundsim_main(n, (char **)args, sink, errs);
    rewind(errs);
    size_t got = fread(g_err, 1, sizeof g_err - 1, errs);
    g_err[got] = '\0';
    fclose(sink);
    fclose(errs);
    return rc;
}

static char g_dir[256];

static void make_tmp(void)
{
    snprintf(g_dir, sizeof g_dir, "/tmp/woundsim-realism-XXXXXX");
    assert_non_null(mkdtemp(g_dir));
}

static void remove_tmp(void)
{
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
    assert_int_equal(system(cmd), 0);
}

/* FNV-1a over every frame's pixels and the truth depth of a capture directory */
static uint64_t capture_hash(const char *dir)
{
    hal_capture *cap = calloc(1, sizeof *cap);
    char err[512];
    assert_non_null(cap);
    if (hal_capture_read(dir, cap, err, sizeof err) != 0) {
        fail_msg("%s", err);
    }
    size_t n = (size_t)cap->width * (size_t)cap->height;
    uint16_t *px = malloc(n * sizeof *px);
    float *z = malloc(n * sizeof *z);
    assert_non_null(px);
    assert_non_null(z);
    uint64_t h = 1469598103934665603ull;
    for (int k = 0; k < cap->nframes; k++) {
        assert_int_equal(hal_capture_load_frame(cap, k, px, err, sizeof err), 0);
        const uint8_t *b = (const uint8_t *)px;
        for (size_t i = 0; i < n * sizeof *px; i++) {
            h = (h ^ b[i]) * 1099511628211ull;
        }
    }
    assert_int_equal(hal_capture_load_truth_depth(cap, z, err, sizeof err), 0);
    const uint8_t *b = (const uint8_t *)z;
    for (size_t i = 0; i < n * sizeof *z; i++) {
        h = (h ^ b[i]) * 1099511628211ull;
    }
    free(px);
    free(z);
    hal_capture_free(cap);
    free(cap);
    return h;
}

/* levels 0-3 of two scenes at 320x200: the same bytes as before the real level */
static void test_levels_0_to_3_are_unchanged(void **state)
{
    static const struct {
        const char *scene, *level;
        uint64_t hash;
    } cases[] = {
        {"bowl-plane", "0", 0x0103ed74a849fa33ull}, {"bowl-plane", "1", 0xbbebafbfea19f5daull}, {"bowl-plane", "2", 0xf5b6003bf2fa0192ull},
        {"bowl-plane", "3", 0x6170c0e9b9737b97ull}, {"heel-ulcer", "2", 0xf6a2d2d67b340dceull}, {"heel-ulcer", "3", 0x5d2763fd86407991ull},
        {"limb-ulcer", "3", 0x438ffc78d34358aaull}, {"limb-ulcer", "1", 0xfb1564123a3d0689ull},
    };
    make_tmp();
    int bad = 0;
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char out[300];
        snprintf(out, sizeof out, "%s/c%zu", g_dir, i);
        int rc = run("render", "--scene", cases[i].scene, "--noise", cases[i].level, "--camera-scale", "0.25",
                     "--out", out, "--no-photo", "--quiet", NULL);
        if (rc != 0) {
            fail_msg("render: %s", g_err);
        }
        uint64_t h = capture_hash(out);
        if (h != cases[i].hash) {
            print_message("%s level %s: hash 0x%016llxull, expected 0x%016llxull\n", cases[i].scene,
                          cases[i].level, (unsigned long long)h, (unsigned long long)cases[i].hash);
            bad++;
        }
    }
    remove_tmp();
    assert_int_equal(bad, 0);
}


/* ---- the renderer's knobs, on small renders -------------------------------------------- */

static void scale_cam(sim_scene *sc, double f)
{
    pde_lens *c = &sc->rig.camera;
    c->fx *= f;
    c->fy *= f;
    c->cx = (c->cx + 0.5) * f - 0.5;
    c->cy = (c->cy + 0.5) * f - 0.5;
    c->width = (int)(c->width * f + 0.5);
    c->height = (int)(c->height * f + 0.5);
}

static void scene_of(const char *name, double scale, sim_scene *sc)
{
    char err[256];
    assert_int_equal(sim_scene_builtin(name, sc), 0);
    if (scale != 1.0) {
        scale_cam(sc, scale);
    }
    if (sim_scene_prepare(sc, err, sizeof err) != 0) {
        fail_msg("%s", err);
    }
}

/* noiseless optics of a level */
static void quiet_optics(int level, sim_optics *o)
{
    assert_int_equal(sim_optics_level(level, o), 0);
    o->read_noise_dn = 0;
    o->e_per_dn = 0;
    o->tremor_mm = o->tremor_deg = 0;
    o->tremor_rms_mm = o->drift_mm_s = 0;
}

static uint16_t *render1(const sim_scene *sc, const sim_optics *o, const pde_pattern *pat)
{
    char err[256];
    sim_renderer *r = sim_renderer_create(sc, o, err, sizeof err);
    assert_non_null(r);
    size_t n = (size_t)sc->rig.camera.width * (size_t)sc->rig.camera.height;
    uint16_t *px = malloc(n * sizeof *px);
    assert_non_null(px);
    assert_int_equal(sim_renderer_frame(r, pat, 1.0, 0, 5, px), 0);
    sim_renderer_destroy(r);
    return px;
}

static pde_pattern pat_of(pde_pattern_kind k)
{
    pde_pattern p;
    memset(&p, 0, sizeof p);
    p.kind = k;
    return p;
}

static void test_real_level_is_level_4_or_real(void **state)
{
    sim_optics o;
    assert_int_equal(sim_level_parse("real"), SIM_LEVEL_REAL);
    assert_int_equal(sim_level_parse("4"), 4);
    assert_int_equal(sim_level_parse("0"), 0);
    assert_int_equal(sim_level_parse("5"), -1);
    assert_int_equal(sim_level_parse("reel"), -1);
    assert_int_equal(sim_level_parse(""), -1);
    assert_int_equal(sim_optics_level(5, &o), -1);
    assert_int_equal(sim_optics_level(4, &o), 0);
    assert_true(o.background > 0 && o.focus_mm > 0 && o.interreflect > 0 && o.tremor_rms_mm > 0 &&
                o.drift_mm_s > 0 && o.gamma > 1 && o.specular > 0.5);
    assert_true(o.tremor_mm == 0); /* motion per unit time, not rescaled per sequence */
    for (int l = 0; l <= 3; l++) {
        assert_int_equal(sim_optics_level(l, &o), 0);
        assert_true(o.background == 0 && o.focus_mm == 0 && o.interreflect == 0 && o.tremor_rms_mm == 0 &&
                    o.drift_mm_s == 0);
    }
    assert_string_equal(sim_rig_for(NULL, 4), "opencv46");
    assert_string_equal(sim_rig_for("real-gray", 4), "real-gray");
    assert_string_equal(sim_rig_for("opencv46", 2), "opencv46");
    assert_null(sim_rig_for("standard", 3));
}

/* the sheet behind a heel: seen where rays miss the heel, dim, and catching the
 * pattern (white brighter than black), with the limb's shadow on it */
static void test_background_sheet_is_dim_and_catches_the_patterns(void **state)
{
    sim_scene sc;
    scene_of("heel-ulcer", 0.25, &sc);
    sim_optics o;
    quiet_optics(1, &o);
    o.ambient = 0.02;
    pde_pattern w = pat_of(PDE_PATTERN_WHITE), b = pat_of(PDE_PATTERN_BLACK);
    uint16_t *w0 = render1(&sc, &o, &w);
    o.background = 2.0;
    o.background_albedo = 0.5;
    uint16_t *w1 = render1(&sc, &o, &w), *b1 = render1(&sc, &o, &b);
    char err[256];
    sim_renderer *r = sim_renderer_create(&sc, &o, err, sizeof err);
    assert_non_null(r);
    assert_int_equal(sim_renderer_set_pose(r, NULL), 0);
    const sim_geom *g = sim_renderer_geom(r);
    size_t n = (size_t)g->width * (size_t)g->height, nbg = 0, nlit = 0, nshadow = 0, nskin = 0;
    double bg_mod = 0, skin_mod = 0;
    for (size_t p = 0; p < n; p++) {
        if (g->flags[p] & SIM_PX_BACKGROUND) {
            assert_false(g->flags[p] & SIM_PX_HIT);
            assert_true(isnan(g->z[p]));  /* not tissue: no truth depth */
            nbg++;
            assert_int_equal(w0[p], sc.sensor.black_level); /* without the sheet: nothing */
            if (g->flags[p] & SIM_PX_LIT) {
                nlit++;
                bg_mod += (double)w1[p] - b1[p];
            } else {
                nshadow++;
            }
        } else if ((g->flags[p] & SIM_PX_LIT) && !(g->flags[p] & SIM_PX_WOUND)) {
            assert_int_equal(w1[p], w0[p]); /* the tissue is untouched */
            skin_mod += (double)w1[p] - b1[p];
            nskin++;
        }
    }
    sim_renderer_destroy(r);
    assert_true(nbg > n / 10);
    assert_true(nlit > nbg / 20);
    assert_true(nshadow > 0);                 /* the limb shadows the sheet */
    bg_mod /= (double)nlit;
    skin_mod /= (double)nskin;
    print_message("background: %zu px (%zu lit), white - black %.1f DN vs skin %.1f DN\n", nbg, nlit, bg_mod,
                  skin_mod);
    assert_true(bg_mod > 10.0);               /* catches the patterns */
    assert_true(bg_mod < 0.35 * skin_mod);    /* and is dim: (1/3)^2 of the light at albedo 0.5 */
    free(w0);
    free(w1);
    free(b1);
}

/* modulation of a 4-step phase of period P over the lit tissue */
static double modulation(const sim_scene *sc, const sim_optics *o, double period)
{
    uint16_t *f[4];
    for (int k = 0; k < 4; k++) {
        pde_pattern p = pat_of(PDE_PATTERN_PHASE);
        p.period = period;
        p.steps = 4;
        p.step = k;
        f[k] = render1(sc, o, &p);
    }
    char err[256];
    sim_renderer *r = sim_renderer_create(sc, o, err, sizeof err);
    assert_int_equal(sim_renderer_set_pose(r, NULL), 0);
    const sim_geom *g = sim_renderer_geom(r);
    size_t n = (size_t)g->width * (size_t)g->height, cnt = 0;
    double acc = 0;
    for (size_t p = 0; p < n; p++) {
        if ((g->flags[p] & SIM_PX_HIT) && (g->flags[p] & SIM_PX_LIT) && g->irr[p] > 0.1f && g->u[p] > 20 &&
            g->u[p] < 1000) {
            double a = (double)f[0][p] - f[2][p], b = (double)f[1][p] - f[3][p];
            acc += 0.5 * sqrt(a * a + b * b) / (g->irr[p] * g->alb[p]);
            cnt++;
        }
    }
    sim_renderer_destroy(r);
    for (int k = 0; k < 4; k++) {
        free(f[k]);
    }
    assert_true(cnt > 1000);
    return acc / (double)cnt;
}

/* depth-dependent defocus: no change at the focal distance, fringes washed out far from it */
static void test_defocus_grows_away_from_the_focal_distance(void **state)
{
    double ratio[2];
    const double dist[2] = {150, 260};
    for (int i = 0; i < 2; i++) {
        sim_scene sc;
        assert_int_equal(sim_scene_builtin("plane", &sc), 0);
        scale_cam(&sc, 0.25);
        sc.pose.distance_mm = dist[i];
        char err[256];
        assert_int_equal(sim_scene_prepare(&sc, err, sizeof err), 0);
        sim_optics o;
        quiet_optics(1, &o);
        o.ambient = 0;
        o.defocus_px = 0.5;
        double m0 = modulation(&sc, &o, 16);
        o.focus_mm = 150;
        o.defocus_gain_px = 6;
        o.camera_defocus_gain_px = 3;
        double m1 = modulation(&sc, &o, 16);
        ratio[i] = m1 / m0;
        print_message("distance %.0f: modulation %.1f -> %.1f\n", dist[i], m0, m1);
    }
    print_message("fringe contrast with / without depth defocus: %.3f at 150 mm, %.3f at 260 mm\n", ratio[0],
                  ratio[1]);
    assert_true(ratio[0] > 0.9);
    assert_true(ratio[1] < 0.6);
}

/* the real-gray rig: Gray bit 1's stripes (4 projector columns) are about 2 camera px */
static void test_real_gray_rig_makes_the_finest_stripe_about_2_pixels(void **state)
{
    sim_scene sc;
    assert_int_equal(sim_scene_builtin("plane", &sc), 0);
    assert_int_equal(sim_rig_named("real-gray", &sc), 0);
    assert_int_equal(sim_rig_named("nonsense", &sc), -1);
    assert_int_equal(sc.rig.camera.width, 1688);
    assert_int_equal(sc.rig.camera.height, 1352);
    assert_int_equal(sc.rig.projector.width, 1824);
    assert_int_equal(sc.sensor.bit_depth, 8);
    char err[256];
    assert_int_equal(sim_scene_prepare(&sc, err, sizeof err), 0);
    sim_optics o;
    quiet_optics(0, &o);
    sim_renderer *r = sim_renderer_create(&sc, &o, err, sizeof err);
    assert_non_null(r);
    assert_int_equal(sim_renderer_set_pose(r, NULL), 0);
    const sim_geom *g = sim_renderer_geom(r);
    /* along the middle row, columns per camera pixel */
    int j = g->height / 2, cnt = 0;
    double acc = 0;
    for (int i = 1; i < g->width; i++) {
        size_t p = (size_t)j * g->width + i;
        if ((g->flags[p] & SIM_PX_LIT) && (g->flags[p - 1] & SIM_PX_LIT) && g->u[p] > 0 && g->u[p] < 1823) {
            acc += fabs((double)g->u[p] - g->u[p - 1]);
            cnt++;
        }
    }
    sim_renderer_destroy(r);
    assert_true(cnt > 500);
    double stripe_px = 4.0 / (acc / cnt);
    print_message("real-gray rig: Gray bit 1 stripe = %.2f camera px\n", stripe_px);
    assert_true(stripe_px > 1.6 && stripe_px < 2.5);
}

/* the opencv46 rig: issue 11's distortion, and the renderer follows it */
static void test_opencv46_rig_distorts_both_lenses(void **state)
{
    sim_scene a, b;
    assert_int_equal(sim_scene_builtin("plane", &a), 0);
    b = a;
    assert_int_equal(sim_rig_named("opencv46", &b), 0);
    assert_true(b.rig.camera.dist[0] == -0.08 && b.rig.camera.dist[1] == 0.05 && b.rig.camera.dist[2] == 0.0005 &&
                b.rig.camera.dist[3] == -0.0003 && b.rig.camera.dist[4] == 0);
    assert_true(b.rig.projector.dist[0] == 0.03 && b.rig.projector.dist[1] == -0.01);
    assert_true(b.rig.camera.fx == 1400 && b.rig.projector.fx == 1200 && b.rig.projector.width == 1024);
    scale_cam(&a, 0.25);
    scale_cam(&b, 0.25);
    char err[256];
    assert_int_equal(sim_scene_prepare(&a, err, sizeof err), 0);
    assert_int_equal(sim_scene_prepare(&b, err, sizeof err), 0);
    sim_optics o;
    quiet_optics(0, &o);
    sim_renderer *ra = sim_renderer_create(&a, &o, err, sizeof err), *rb = sim_renderer_create(&b, &o, err, sizeof err);
    assert_int_equal(sim_renderer_set_pose(ra, NULL), 0);
    assert_int_equal(sim_renderer_set_pose(rb, NULL), 0);
    const sim_geom *ga = sim_renderer_geom(ra), *gb = sim_renderer_geom(rb);
    /* a corner pixel moves by several projector columns, the centre hardly */
    size_t corner = (size_t)10 * ga->width + 10, centre = (size_t)(ga->height / 2) * ga->width + ga->width / 2;
    double dc = fabs((double)ga->u[corner] - gb->u[corner]), dm = fabs((double)ga->u[centre] - gb->u[centre]);
    print_message("opencv46 rig: projector column moves %.2f at a corner, %.2f at the centre\n", dc, dm);
    assert_true(dc > 3.0);
    assert_true(dm < dc / 4);
    sim_renderer_destroy(ra);
    sim_renderer_destroy(rb);
}

/* a moist bed: highlights strong enough to saturate, only in the wound */
static void test_moist_bed_highlights_saturate(void **state)
{
    sim_scene sc;
    scene_of("bowl-plane", 0.25, &sc);
    sim_optics o;
    quiet_optics(2, &o);
    pde_pattern w = pat_of(PDE_PATTERN_WHITE);
    o.specular = 0;
    uint16_t *a = render1(&sc, &o, &w);
    sim_optics real;
    sim_optics_level(4, &real);
    o.specular = real.specular;
    o.shininess = real.shininess;
    uint16_t *b = render1(&sc, &o, &w);
    char err[256];
    sim_renderer *r = sim_renderer_create(&sc, &o, err, sizeof err);
    assert_int_equal(sim_renderer_set_pose(r, NULL), 0);
    const sim_geom *g = sim_renderer_geom(r);
    size_t n = (size_t)g->width * (size_t)g->height, sat0 = 0, sat1 = 0, skin_changed = 0;
    const int maxv = (1 << sc.sensor.bit_depth) - 1;
    for (size_t p = 0; p < n; p++) {
        sat0 += a[p] == maxv;
        if (b[p] == maxv) {
            sat1++;
            assert_true(g->flags[p] & SIM_PX_WOUND);
        }
        /* nothing changes where the surface has no moist highlight (the skin) */
        skin_changed += g->spec[p] == 0 && a[p] != b[p];
    }
    sim_renderer_destroy(r);
    print_message("saturated pixels: %zu without, %zu with the moist bed\n", sat0, sat1);
    assert_int_equal(sat0, 0);
    assert_true(sat1 >= 20);
    assert_int_equal(skin_changed, 0);
    free(a);
    free(b);
}

/* interreflection: brighter deep in the bed than near its edge, nothing on the skin */
static void test_interreflection_lights_the_deep_bed(void **state)
{
    sim_scene sc;
    scene_of("deep-crater", 0.25, &sc);
    sim_optics o;
    quiet_optics(1, &o);
    pde_pattern w = pat_of(PDE_PATTERN_WHITE);
    uint16_t *a = render1(&sc, &o, &w);
    o.interreflect = 1.0;
    uint16_t *b = render1(&sc, &o, &w);
    char err[256];
    sim_renderer *r = sim_renderer_create(&sc, &o, err, sizeof err);
    assert_int_equal(sim_renderer_set_pose(r, NULL), 0);
    const sim_geom *g = sim_renderer_geom(r);
    size_t n = (size_t)g->width * (size_t)g->height, nd = 0, ns = 0;
    double gain_deep = 0, gain_shallow = 0;
    const int blk = sc.sensor.black_level;
    for (size_t p = 0; p < n; p++) {
        if (!(g->flags[p] & SIM_PX_WOUND)) {
            assert_int_equal(a[p], b[p]);
        } else if (a[p] > blk + 20) {
            double gn = ((double)b[p] - blk) / ((double)a[p] - blk);
            if (g->cav[p] > 0.3f) {
                gain_deep += gn;
                nd++;
            } else if (g->cav[p] > 0 && g->cav[p] < 0.1f) {
                gain_shallow += gn;
                ns++;
            }
        }
    }
    sim_renderer_destroy(r);
    assert_true(nd > 100 && ns > 20);
    gain_deep /= (double)nd;
    gain_shallow /= (double)ns;
    print_message("interreflection: under white the deep bed is %.3fx, the edge %.3fx as bright\n", gain_deep,
                  gain_shallow);
    assert_true(gain_deep > 1.05 && gain_deep < 1.5);
    assert_true(gain_deep > gain_shallow + 0.03);
    free(a);
    free(b);
}

/* gamma error: mid-grey comes out v^gamma */
static void test_real_gamma_error_darkens_mid_grey(void **state)
{
    sim_scene sc;
    scene_of("plane", 0.25, &sc);
    sim_optics o;
    quiet_optics(0, &o);
    pde_pattern ph = pat_of(PDE_PATTERN_PHASE);
    ph.period = 1024;
    ph.steps = 4;
    uint16_t *a = render1(&sc, &o, &ph);
    sim_optics real;
    sim_optics_level(4, &real);
    o.gamma = real.gamma;
    uint16_t *b = render1(&sc, &o, &ph);
    double sa = 0, sb = 0;
    size_t n = (size_t)sc.rig.camera.width * (size_t)sc.rig.camera.height;
    for (size_t p = 0; p < n; p++) {
        sa += a[p] - sc.sensor.black_level;
        sb += b[p] - sc.sensor.black_level;
    }
    print_message("gamma %.2f: mean signal %.3f of gamma 1\n", real.gamma, sb / sa);
    assert_true(sb < 0.97 * sa);
    free(a);
    free(b);
}

/* ---- motion per unit time ----------------------------------------------------------------- */

static void test_hand_tremor_has_its_rms_and_band(void **state)
{
    sim_hand h;
    sim_hand_init(&h, 42, 0.3, 0.0);
    double ss = 0, prev[3] = {0};
    int crossings = 0, n = 200000;
    double dt = 20.0 / n;
    for (int k = 0; k < n; k++) {
        double v[3];
        sim_hand_at(&h, k * dt, v);
        ss += v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        if (k > 0) {
            for (int a = 0; a < 3; a++) {
                crossings += (v[a] > 0) != (prev[a] > 0);
            }
        }
        memcpy(prev, v, sizeof prev);
    }
    double rms = sqrt(ss / n);
    double rate = crossings / 3.0 / 20.0 / 2.0; /* mean frequency, Hz */
    print_message("tremor: RMS %.4f mm, mean frequency %.2f Hz\n", rms, rate);
    assert_true(fabs(rms - 0.3) < 0.03);
    assert_true(rate > 8.0 && rate < 12.0);
    for (int a = 0; a < 3; a++) {
        for (int k = 0; k < 3; k++) {
            assert_true(h.freq[a][k] >= 8.0 && h.freq[a][k] <= 12.0);
        }
    }
}

/* drift at its speed; about the sequence's mean; a shorter sequence sees less motion */
static void test_drift_per_unit_time_and_shorter_sequences_see_less(void **state)
{
    sim_hand h;
    sim_hand_init(&h, 7, 0.0, 1.0);
    double v[3];
    sim_hand_at(&h, 0.5, v);
    assert_near(sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]), 0.5, 1e-12);
    const double period = 1.0 / 60.0;
    double rms[2];
    const int lens[2] = {10, 46};
    for (int i = 0; i < 2; i++) {
        double mean[3], sum[3] = {0}, ss = 0;
        sim_hand_mean(&h, 0.0, period, lens[i], mean);
        for (int k = 0; k < lens[i]; k++) {
            sim_rigid m;
            sim_rigid_identity(&m);
            sim_hand_apply(&h, k * period, mean, &m);
            for (int a = 0; a < 3; a++) {
                sum[a] += m.t[a];
                ss += m.t[a] * m.t[a];
            }
        }
        for (int a = 0; a < 3; a++) {
            assert_near(sum[a], 0.0, 1e-12); /* truth at the sequence's mean pose */
        }
        rms[i] = sqrt(ss / lens[i]);
    }
    /* a ramp's RMS about its mean: v T sqrt((n^2 - 1) / 12) / n ... proportional to length */
    double expect = sqrt((10.0 * 10 - 1) / (46.0 * 46 - 1));
    print_message("drift 1 mm/s: RMS %.4f mm over 10 frames, %.4f over 46\n", rms[0], rms[1]);
    assert_near(rms[0] / rms[1], expect, 1e-9);
}

/* the export renders a pose per frame from the motion per unit time */
static void test_render_moves_per_unit_time(void **state)
{
    make_tmp();
    char a[300], b[300];
    snprintf(a, sizeof a, "%s/still", g_dir);
    snprintf(b, sizeof b, "%s/moving", g_dir);
    assert_int_equal(run("render", "--scene", "bowl-plane", "--noise", "0", "--camera-scale", "0.25", "--patterns",
                         "fine-cue", "--out", a, "--no-photo", "--quiet", NULL),
                     0);
    assert_int_equal(run("render", "--scene", "bowl-plane", "--noise", "0", "--camera-scale", "0.25", "--patterns",
                         "fine-cue", "--drift", "5", "--fps", "30", "--out", b, "--no-photo", "--quiet", NULL),
                     0);
    hal_capture *ca = calloc(1, sizeof *ca), *cb = calloc(1, sizeof *cb);
    char err[512];
    assert_int_equal(hal_capture_read(a, ca, err, sizeof err), 0);
    assert_int_equal(hal_capture_read(b, cb, err, sizeof err), 0);
    assert_int_equal(cb->nframes, 6);
    assert_near(cb->frames[1].t_us, 33333.0, 1.0);
    size_t n = (size_t)ca->width * (size_t)ca->height;
    uint16_t *pa = malloc(n * 2), *pb = malloc(n * 2);
    float *za = malloc(n * 4), *zb = malloc(n * 4);
    int changed = 0;
    for (int k = 0; k < 6; k++) {
        assert_int_equal(hal_capture_load_frame(ca, k, pa, err, sizeof err), 0);
        assert_int_equal(hal_capture_load_frame(cb, k, pb, err, sizeof err), 0);
        changed += memcmp(pa, pb, n * 2) != 0;
    }
    assert_int_equal(changed, 6); /* every frame at its own pose (none at the mean exactly) */
    assert_int_equal(hal_capture_load_truth_depth(ca, za, err, sizeof err), 0);
    assert_int_equal(hal_capture_load_truth_depth(cb, zb, err, sizeof err), 0);
    assert_memory_equal(za, zb, n * 4); /* the truth stays at the nominal (mean) pose */
    free(pa);
    free(pb);
    free(za);
    free(zb);
    hal_capture_free(ca);
    hal_capture_free(cb);
    free(ca);
    free(cb);
    remove_tmp();
}


/* the simulated device moves per unit time from pattern 0's showing, about the set's mean:
 * each frame equals a direct render at the pose the hand had at that frame's time */
static void test_device_moves_per_unit_time_about_the_sets_mean(void **state)
{
    sim_scene sc;
    scene_of("bowl-plane", 0.125, &sc);
    sim_optics o;
    quiet_optics(0, &o);
    o.tremor_rms_mm = 0.4;
    o.drift_mm_s = 20.0;
    sim_device d;
    assert_int_equal(sim_device_init(&d, &sc, &o, 9, NULL, 0), 0);
    hal_camera cam = sim_device_camera(&d);
    hal_projector proj = sim_device_projector(&d);
    pde_pattern p[8];
    int np = 0;
    assert_int_equal(pde_pattern_named_set("fine-cue", 1024, 768, p, 8, &np), 0);
    assert_int_equal(proj.ops->load(proj.ctx, p, np), 0);
    hal_camera_format f = {0, 0, HAL_PIX_Y16, 10};
    assert_int_equal(cam.ops->open(cam.ctx, &f), 0);
    assert_int_equal(cam.ops->start(cam.ctx, 2), 0);
    /* a frame before the set starts: the clock runs, the hand's time does not yet */
    d.now_us += 5 * d.frame_period_us;
    sim_hand h;
    sim_hand_init(&h, sim_rng_derive(9, 8), 0.4, 20.0);
    double mean[3];
    sim_hand_mean(&h, 0.0, 1e-6 * (double)d.frame_period_us, np, mean);
    sim_renderer *ren = sim_renderer_create(&sc, &o, NULL, 0);
    assert_non_null(ren);
    size_t n = (size_t)f.width * (size_t)f.height;
    uint16_t *want = malloc(n * sizeof *want);
    int64_t t0 = -1;
    for (int k = 0; k < np; k++) {
        assert_int_equal(proj.ops->show(proj.ctx, k), 0);
        hal_frame fr;
        assert_int_equal(cam.ops->dequeue(cam.ctx, &fr, 1000), 0);
        if (k == 0) {
            t0 = fr.timestamp_us;
        }
        sim_rigid m;
        sim_rigid_identity(&m);
        sim_hand_apply(&h, 1e-6 * (double)(fr.timestamp_us - t0), mean, &m);
        assert_int_equal(sim_renderer_set_pose(ren, &m), 0);
        assert_int_equal(sim_renderer_frame(ren, &p[k], 1.0, 0, 0, want), 0);
        int diff = 0;
        for (int y = 0; y < fr.height; y++) {
            for (int x = 0; x < fr.width; x++) {
                diff += hal_frame_pixel(&fr, x, y) != want[(size_t)y * fr.width + x];
            }
        }
        assert_int_equal(diff, 0);
        assert_int_equal(cam.ops->requeue(cam.ctx, &fr), 0);
    }
    free(want);
    sim_renderer_destroy(ren);
    cam.ops->close(cam.ctx);
    proj.ops->close(proj.ctx);
    sim_device_free(&d);
}

/* ---- pattern sets and rigs on the command line and in the sim backend ------------------- */

static void read_cap(const char *dir, hal_capture *cap)
{
    char err[512];
    if (hal_capture_read(dir, cap, err, sizeof err) != 0) {
        fail_msg("%s", err);
    }
}

static void test_render_takes_named_sets_pattern_files_and_rigs(void **state)
{
    make_tmp();
    char out[300], file[300];
    hal_capture *cap = calloc(1, sizeof *cap);
    assert_non_null(cap);
    /* a named set */
    snprintf(out, sizeof out, "%s/a", g_dir);
    assert_int_equal(run("render", "--scene", "plane", "--noise", "0", "--camera-scale", "0.125", "--patterns",
                         "tri-freq", "--out", out, "--no-photo", "--quiet", NULL),
                     0);
    read_cap(out, cap);
    assert_int_equal(cap->nframes, 9);
    assert_int_equal(cap->frames[8].pattern.kind, PDE_PATTERN_PHASE);
    assert_near(cap->frames[8].pattern.period, 100.0, 0);
    hal_capture_free(cap);
    /* a file: the capture format's pattern objects, in capture order */
    snprintf(file, sizeof file, "%s/set.json", g_dir);
    FILE *f = fopen(file, "w");
    assert_non_null(f);
    fputs("[{\"kind\": \"black\"}, {\"kind\": \"gray\", \"axis\": \"y\", \"bit\": 8, \"inverted\": true},\n"
          " {\"kind\": \"phase\", \"axis\": \"x\", \"period\": 40.5, \"steps\": 5, \"step\": 4}]\n", f);
    fclose(f);
    snprintf(out, sizeof out, "%s/b", g_dir);
    assert_int_equal(run("render", "--scene", "plane", "--noise", "0", "--camera-scale", "0.125", "--patterns", file,
                         "--out", out, "--no-photo", "--quiet", NULL),
                     0);
    read_cap(out, cap);
    assert_int_equal(cap->nframes, 3);
    assert_int_equal(cap->frames[0].pattern.kind, PDE_PATTERN_BLACK);
    assert_int_equal(cap->frames[1].pattern.axis, PDE_AXIS_Y);
    assert_int_equal(cap->frames[1].pattern.bit, 8);
    assert_true(cap->frames[1].pattern.inverted);
    assert_near(cap->frames[2].pattern.period, 40.5, 0);
    assert_int_equal(cap->frames[2].pattern.step, 4);
    hal_capture_free(cap);
    /* opencv46: its 46 frames and its distorted rig */
    snprintf(out, sizeof out, "%s/c", g_dir);
    assert_int_equal(run("render", "--scene", "plane", "--noise", "0", "--camera-scale", "0.125", "--patterns",
                         "opencv46", "--out", out, "--no-photo", "--quiet", NULL),
                     0);
    read_cap(out, cap);
    assert_int_equal(cap->nframes, 46);
    assert_near(cap->rig.camera.dist[0], -0.08, 1e-12);
    assert_near(cap->rig.projector.dist[0], 0.03, 1e-12);
    hal_capture_free(cap);
    /* real-gray: its rig, an 8-bit sensor; --rig default overrides the set's */
    snprintf(out, sizeof out, "%s/d", g_dir);
    assert_int_equal(run("render", "--scene", "plane", "--noise", "real", "--camera-scale", "0.125", "--patterns",
                         "real-gray", "--tremor-rms", "0", "--drift", "0", "--out", out, "--no-photo", "--quiet", NULL),
                     0);
    read_cap(out, cap);
    assert_int_equal(cap->nframes, 12);
    assert_int_equal(cap->width, 211);
    assert_int_equal(cap->bit_depth, 8);
    assert_int_equal(cap->rig.projector.width, 1824);
    assert_int_equal(cap->frames[11].pattern.bit, 1);
    hal_capture_free(cap);
    snprintf(out, sizeof out, "%s/e", g_dir);
    assert_int_equal(run("render", "--scene", "plane", "--noise", "0", "--camera-scale", "0.125", "--patterns",
                         "gray-full", "--rig", "opencv46", "--out", out, "--no-photo", "--quiet", NULL),
                     0);
    read_cap(out, cap);
    assert_int_equal(cap->nframes, 22);
    assert_near(cap->rig.camera.dist[1], 0.05, 1e-12);
    hal_capture_free(cap);
    free(cap);
    /* refusals: one line, usage (2) for a bad name, failure (1) naming a bad file's entry */
    snprintf(out, sizeof out, "%s/x", g_dir);
    assert_int_equal(run("render", "--scene", "plane", "--patterns", "fine-queue", "--out", out, NULL), 2);
    assert_non_null(strstr(g_err, "fine-queue: neither a named set"));
    assert_int_equal(run("render", "--scene", "plane", "--rig", "cheap", "--out", out, NULL), 2);
    assert_non_null(strstr(g_err, "--rig cheap"));
    assert_int_equal(run("render", "--scene", "plane", "--fps", "0", "--out", out, NULL), 2);
    f = fopen(file, "w");
    fputs("[{\"kind\": \"white\"}, {\"kind\": \"gray\", \"axis\": \"x\"}]", f);
    fclose(f);
    assert_int_equal(run("render", "--scene", "plane", "--patterns", file, "--out", out, NULL), 1);
    assert_non_null(strstr(g_err, "set.json"));
    assert_non_null(strstr(g_err, "[1]"));
    assert_non_null(strstr(g_err, "bit"));
    assert_non_null(strchr(g_err, '\n'));
    assert_true(strchr(g_err, '\n')[1] == '\0');
    f = fopen(file, "w");
    fputs("[{\"kind\": \"gray\", \"axis\": \"x\", \"bit\": 12}]", f);
    fclose(f);
    assert_int_equal(run("render", "--scene", "plane", "--patterns", file, "--out", out, NULL), 1);
    assert_non_null(strstr(g_err, "out of range"));
    f = fopen(file, "w");
    fputs("{\"kind\": \"white\"}", f);
    fclose(f);
    assert_int_equal(run("render", "--scene", "plane", "--patterns", file, "--out", out, NULL), 1);
    assert_non_null(strstr(g_err, "array"));
    struct stat st;
    assert_true(stat(out, &st) != 0); /* nothing written on a refusal */
    remove_tmp();
}

static void test_sim_backend_takes_patterns_rig_and_motion(void **state)
{
    hal_device dev;
    const hal_backend *be = NULL;
    char err[512];
    assert_int_equal(hal_device_open("sim:plane,noise=real,patterns=wb-fine-cue4,tremor_rms=0.1,drift_speed=0.5,fps=30",
                                     &dev, &be, err, sizeof err),
                     0);
    assert_int_equal(dev.npatterns, 10);
    assert_non_null(dev.patterns);
    assert_int_equal(dev.capture->nframes, 10);
    assert_near(dev.capture->frames[1].t_us, 33333.0, 1.0);
    assert_near(dev.rig->camera.dist[0], -0.08, 1e-12); /* the real level's rig */
    be->close(&dev);
    assert_int_equal(hal_device_open("sim:plane,patterns=real-gray", &dev, &be, err, sizeof err), 0);
    assert_int_equal(dev.rig->camera.width, 1688);
    assert_int_equal(dev.npatterns, 12);
    be->close(&dev);
    assert_int_equal(hal_device_open("sim:plane", &dev, &be, err, sizeof err), 0);
    assert_int_equal(dev.npatterns, 0); /* the standard set, as before */
    assert_near(dev.rig->camera.dist[0], 0, 0);
    be->close(&dev);
    assert_true(hal_device_open("sim:plane,patterns=nonsense", &dev, &be, err, sizeof err) != 0);
    assert_non_null(strstr(err, "nonsense"));
    assert_true(hal_device_open("sim:plane,rig=cheap", &dev, &be, err, sizeof err) != 0);
    assert_non_null(strstr(err, "rig=cheap"));
    assert_true(hal_device_open("sim:plane,noise=5", &dev, &be, err, sizeof err) != 0);
    assert_true(hal_device_open("sim:plane,tremor_rms=-1", &dev, &be, err, sizeof err) != 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_levels_0_to_3_are_unchanged),
        cmocka_unit_test(test_real_level_is_level_4_or_real),
        cmocka_unit_test(test_background_sheet_is_dim_and_catches_the_patterns),
        cmocka_unit_test(test_defocus_grows_away_from_the_focal_distance),
        cmocka_unit_test(test_real_gray_rig_makes_the_finest_stripe_about_2_pixels),
        cmocka_unit_test(test_opencv46_rig_distorts_both_lenses),
        cmocka_unit_test(test_moist_bed_highlights_saturate),
        cmocka_unit_test(test_interreflection_lights_the_deep_bed),
        cmocka_unit_test(test_real_gamma_error_darkens_mid_grey),
        cmocka_unit_test(test_hand_tremor_has_its_rms_and_band),
        cmocka_unit_test(test_drift_per_unit_time_and_shorter_sequences_see_less),
        cmocka_unit_test(test_render_moves_per_unit_time),
        cmocka_unit_test(test_device_moves_per_unit_time_about_the_sets_mean),
        cmocka_unit_test(test_render_takes_named_sets_pattern_files_and_rigs),
        cmocka_unit_test(test_sim_backend_takes_patterns_rig_and_motion),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
