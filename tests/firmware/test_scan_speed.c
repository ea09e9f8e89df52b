/*
 * The scan's speed paths give the results of the plain one. Decoding and triangulating
 * on 1, 2 or 4 threads (the context's pool, the decoder's and triangulation's bands)
 * give identical outputs, in a persistent context as in one-shot scans, and so does a
 * scan of the depth alone. The frames the decoder passes over are not
 * loaded: a replayed 46-frame capture
 * (opencv46: its 20 row Gray frames are the other axis) scans to the same depth and
 * counts with those frames' samples spoilt as without, and the session asks the
 * camera for them without samples only when its sink does not read them (a tee with a
 * capture writer reads every frame). Rendered by host-sim at half the camera's size,
 * level 1, seed 1.
 */
#include "testkit.h"
#include "fw/capture_sink.h"
#include "fw/ctx.h"
#include "fw/scan.h"
#include "hal/backend.h"
#include "hal/capture.h"
#include "sim/export.h"
#include "sim/render.h"
#include "sim/scene.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static char g_dir[64];
static char g_cap[128];
static pde_pattern g_pats[HAL_CAPTURE_MAX_FRAMES];
static int g_n;

static int setup_group(void **state)
{
    (void)state;
    snprintf(g_dir, sizeof g_dir, "/tmp/test_scan_speed.XXXXXX");
    if (mkdtemp(g_dir) == NULL) {
        return -1;
    }
    sim_scene sc;
    char err[512];
    if (sim_scene_builtin("bowl-plane", &sc) != 0 || sim_rig_named("opencv46", &sc) != 0) {
        return -1;
    }
    pde_lens *c = &sc.rig.camera; /* half the camera, as woundsim's --camera-scale 0.5 */
    c->fx *= 0.5;
    c->fy *= 0.5;
    c->cx = (c->cx + 0.5) * 0.5 - 0.5;
    c->cy = (c->cy + 0.5) * 0.5 - 0.5;
    c->width /= 2;
    c->height /= 2;
    if (sim_scene_prepare(&sc, err, sizeof err) != 0 ||
        sim_patterns_resolve("opencv46", &sc.rig, g_pats, HAL_CAPTURE_MAX_FRAMES, &g_n, err,
                             sizeof err) != 0) {
        fprintf(stderr, "test_scan_speed: %s\n", err);
        return -1;
    }
    sim_optics o;
    sim_optics_level(1, &o);
    sim_export_opts x;
    sim_export_defaults(&x);
    x.photo = false;
    x.patterns = g_pats;
    x.npatterns = g_n;
    snprintf(g_cap, sizeof g_cap, "%s/o46", g_dir);
    if (sim_export_capture(&sc, &o, &x, g_cap, NULL, err, sizeof err) != 0) {
        fprintf(stderr, "test_scan_speed: %s\n", err);
        return -1;
    }
    return 0;
}

static int teardown_group(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
    return system(cmd) == 0 ? 0 : -1;
}

typedef struct result {
    int rc;
    size_t n, valid;
    uint32_t counts[PDE_SL_NSTATUS];
    float *Z;
    int frames_fed;
    char err[512];
} result;

/* Replays dir (a tee into a capture writer to wdir when wdir is not NULL) and scans it. */
static void scan(const char *dir, const char *wdir, result *out)
{
    char spec[200], err[512] = "";
    snprintf(spec, sizeof spec, "replay:%s", dir);
    hal_device dev;
    const hal_backend *be = NULL;
    if (hal_device_open(spec, &dev, &be, err, sizeof err) != 0) {
        fail_msg("hal_device_open(%s): %s", spec, err);
    }
    fw_capture_sink w;
    fw_sink ws;
    fw_scan_opts so = fw_scan_defaults();
    if (wdir != NULL) {
        fw_capture_sink_init(&w, wdir, dev.capture);
        ws = fw_capture_sink_ops(&w);
        so.tee = &ws;
    }
    fw_scan s;
    memset(out, 0, sizeof *out);
    out->rc = fw_scan_run(&dev, &so, &s, out->err, sizeof out->err);
    if (out->rc == 0) {
        out->n = (size_t)s.width * (size_t)s.height;
        out->valid = s.valid;
        memcpy(out->counts, s.counts, sizeof out->counts);
        out->frames_fed = s.session.frames_fed;
        out->Z = malloc(out->n * sizeof *out->Z);
        for (size_t i = 0; i < out->n; i++) {
            out->Z[i] = (float)s.Z[i];
        }
        fw_scan_free(&s);
    }
    if (wdir != NULL) {
        fw_capture_sink_free(&w);
    }
    be->close(&dev);
}

static void test_passed_over_frames_are_not_loaded(void **state)
{
    (void)state;
    result all, some;
    scan(g_cap, NULL, &all);
    if (all.rc != 0) {
        fail_msg("scan of the whole capture: %s", all.err);
    }
    assert_true(all.valid > all.n / 2);
    assert_int_equal(all.frames_fed, g_n);
    /* the row Gray frames' samples spoilt (above maxval: loading one fails): never
     * loaded, the same result */
    int gone = 0;
    for (int k = 0; k < g_n; k++) {
        if (g_pats[k].kind == PDE_PATTERN_GRAY && g_pats[k].axis == PDE_AXIS_Y) {
            char p[200];
            snprintf(p, sizeof p, "%s/frame_%03d.pgm", g_cap, k);
            FILE *f = fopen(p, "r+b");
            assert_non_null(f);
            assert_int_equal(fseek(f, -(long)(2 * all.n), SEEK_END), 0);
            for (size_t i = 0; i < 2 * all.n; i++) {
                fputc(0xFF, f);
            }
            assert_int_equal(fclose(f), 0);
            gone++;
        }
    }
    assert_int_equal(gone, 20);
    scan(g_cap, NULL, &some);
    if (some.rc != 0) {
        fail_msg("scan without the row Gray frames: %s", some.err);
    }
    assert_int_equal(some.valid, all.valid);
    assert_memory_equal(some.counts, all.counts, sizeof all.counts);
    assert_memory_equal(some.Z, all.Z, all.n * sizeof *all.Z);
    free(some.Z);
    /* a capture writer reads every frame: with it teed, the spoilt frames are noticed */
    char wdir[160];
    snprintf(wdir, sizeof wdir, "%s/copy", g_dir);
    assert_int_equal(mkdir(wdir, 0755), 0);
    scan(g_cap, wdir, &some);
    assert_true(some.rc != 0);
    if (strstr(some.err, "frame_026.pgm") == NULL) {
        fail_msg("with a capture writer: expected frame_026.pgm refused, got %d: %s", some.rc, some.err);
    }
    free(some.Z);
    free(all.Z);
}

typedef struct full {
    int rc;
    size_t n;
    int32_t *x;
    uint8_t *st;
    pde_real *Z;
    uint32_t counts[PDE_SL_NSTATUS];
    pde_sl_verdict v;
} full;

/* Scans the capture on `threads` threads, in c (NULL: one-shot), keeping every output;
 * depth_only: Z alone (fw_scan_opts.depth_only). */
static void scan_opts(fw_ctx *c, int threads, bool depth_only, full *o)
{
    char spec[200], err[512] = "";
    snprintf(spec, sizeof spec, "replay:%s", g_cap);
    hal_device dev;
    const hal_backend *be = NULL;
    if (hal_device_open(spec, &dev, &be, err, sizeof err) != 0) {
        fail_msg("hal_device_open(%s): %s", spec, err);
    }
    fw_scan_opts so = fw_scan_defaults();
    so.threads = threads;
    so.depth_only = depth_only;
    fw_scan s;
    o->rc = c != NULL ? fw_scan_run_in(c, &dev, &so, &s, err, sizeof err)
                      : fw_scan_run(&dev, &so, &s, err, sizeof err);
    if (o->rc != 0) {
        fail_msg("scan on %d threads: %s", threads, err);
    }
    o->n = (size_t)s.width * (size_t)s.height;
    o->x = malloc(o->n * sizeof *o->x);
    o->st = malloc(o->n);
    o->Z = malloc(o->n * sizeof *o->Z);
    memcpy(o->x, s.x_q16, o->n * sizeof *o->x);
    memcpy(o->st, s.status, o->n);
    memcpy(o->Z, s.Z, o->n * sizeof *o->Z);
    memcpy(o->counts, s.counts, sizeof o->counts);
    o->v = s.verdict;
    if (depth_only) {
        assert_null(s.X);
        assert_null(s.Y);
        assert_null(s.sigma);
    } else {
        assert_non_null(s.X);
        assert_non_null(s.sigma);
    }
    if (c != NULL) {
        assert_int_equal(c->pool.nthreads, threads > 1 ? threads : 0);
    }
    fw_scan_free(&s);
    be->close(&dev);
}

static void scan_threads(fw_ctx *c, int threads, full *o)
{
    scan_opts(c, threads, false, o);
}

static void assert_same_full(const full *a, const full *b, const char *what)
{
    assert_int_equal(a->n, b->n);
    for (size_t i = 0; i < a->n; i++) {
        if (a->x[i] != b->x[i] || a->st[i] != b->st[i] ||
            memcmp(&a->Z[i], &b->Z[i], sizeof a->Z[i]) != 0) {
            fail_msg("%s: pixel %zu differs: x %d / %d, status %u / %u, Z %.17g / %.17g", what, i,
                     a->x[i], b->x[i], a->st[i], b->st[i], (double)a->Z[i], (double)b->Z[i]);
        }
    }
    assert_memory_equal(a->counts, b->counts, sizeof a->counts);
    assert_memory_equal(&a->v, &b->v, sizeof a->v);
}

static void free_full(full *o)
{
    free(o->x);
    free(o->st);
    free(o->Z);
}

static void test_one_two_and_four_threads_give_identical_outputs(void **state)
{
    (void)state;
    full ref, got;
    scan_threads(NULL, 1, &ref);
    assert_true(ref.counts[PDE_SL_VALID] > ref.n / 2);
    static const int order[] = {2, 4, 1, 4, 2};
    fw_ctx *c = fw_ctx_new();
    assert_non_null(c);
    for (size_t i = 0; i < sizeof order / sizeof order[0]; i++) {
        char what[64];
        snprintf(what, sizeof what, "%d threads in a context, run %zu", order[i], i);
        scan_threads(c, order[i], &got);
        assert_same_full(&ref, &got, what);
        free_full(&got);
    }
    fw_ctx_delete(c);
    scan_threads(NULL, 4, &got); /* one-shot: the pool is the scan's own */
    assert_same_full(&ref, &got, "4 threads, one-shot");
    free_full(&got);
    /* the depth alone: the same Z, X, Y and sigma neither allocated nor written */
    scan_opts(NULL, 2, true, &got);
    assert_same_full(&ref, &got, "depth only, 2 threads, one-shot");
    free_full(&got);
    c = fw_ctx_new();
    scan_opts(c, 1, true, &got);
    assert_same_full(&ref, &got, "depth only, in a context");
    free_full(&got);
    scan_threads(c, 1, &got); /* and a full scan after it in the same context */
    assert_same_full(&ref, &got, "full after depth only, in a context");
    free_full(&got);
    fw_ctx_delete(c);
    free_full(&ref);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_one_two_and_four_threads_give_identical_outputs),
        cmocka_unit_test(test_passed_over_frames_are_not_loaded),
    };
    return cmocka_run_group_tests(tests, setup_group, teardown_group);
}
