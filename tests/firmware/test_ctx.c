/*
 * The persistent context (fw/ctx.h): a device's second and later measurements in one
 * context give what the one-shot calls give, whatever was measured before; the
 * context's memory and triangulator are kept; the coarse lid agrees with the fine one.
 *
 * Two host-sim captures (bowl-plane, limb-ulcer; level 2, seed 1) are written to a
 * scratch directory once and replayed through the HAL, as the benchmark does.
 */
#include "testkit.h"
#include "fw/ctx.h"
#include "fw/measure.h"
#include "fw/scan.h"
#include "pdecore/wound.h"
#include "hal/backend.h"
#include "hal/capture.h"
#include "sim/export.h"
#include "sim/render.h"
#include "sim/scene.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char g_dir[64];
static char g_cap[2][128]; /* bowl-plane, limb-ulcer */

static int setup_group(void **state)
{
    (void)state;
    snprintf(g_dir, sizeof g_dir, "/tmp/test_ctx.XXXXXX");
    if (mkdtemp(g_dir) == NULL) {
        return -1;
    }
    static const char *const scenes[2] = {"bowl-plane", "limb-ulcer"};
    for (int i = 0; i < 2; i++) {
        sim_scene sc;
        char err[512];
        if (sim_scene_builtin(scenes[i], &sc) != 0 || sim_scene_prepare(&sc, err, sizeof err) != 0) {
            return -1;
        }
        sim_optics o;
        sim_optics_level(2, &o);
        sim_export_opts x;
        sim_export_defaults(&x);
        x.photo = false;
        snprintf(g_cap[i], sizeof g_cap[i], "%s/%s", g_dir, scenes[i]);
        if (sim_export_capture(&sc, &o, &x, g_cap[i], NULL, err, sizeof err) != 0) {
            fprintf(stderr, "test_ctx: %s\n", err);
            return -1;
        }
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
    fw_metrics m;
    double model_rms, record_rms;
    int nan_off_lid;  /* pixels OUTSIDE the mask whose lid is not NaN */
    int lid_on;       /* pixels with a lid */
} result;

/* Replays capture `which` and measures it, in c (NULL: the one-shot calls). */
static void measure(fw_ctx *c, int which, const fw_measure_opts *mo, result *out)
{
    char spec[160], err[512] = "";
    snprintf(spec, sizeof spec, "replay:%s", g_cap[which]);
    hal_device dev;
    const hal_backend *be = NULL;
    if (hal_device_open(spec, &dev, &be, err, sizeof err) != 0) {
        fail_msg("hal_device_open(%s): %s", spec, err);
    }
    fw_scan s;
    fw_measurement m;
    int rc = c != NULL ? fw_scan_run_in(c, &dev, NULL, &s, err, sizeof err)
                       : fw_scan_run(&dev, NULL, &s, err, sizeof err);
    if (rc != 0) {
        be->close(&dev);
        fail_msg("scan of %s: %s", spec, err);
    }
    assert_true(s.borrowed == (c != NULL));
    rc = c != NULL ? fw_measure_in(c, &s, dev.capture, mo, &m, err, sizeof err)
                   : fw_measure(&s, dev.capture, mo, &m, err, sizeof err);
    if (rc != 0) {
        fw_scan_free(&s);
        be->close(&dev);
        fail_msg("measurement of %s: %s", spec, err);
    }
    assert_true(m.borrowed == (c != NULL));
    out->m = m.report.m;
    out->model_rms = m.report.model.rms_mm;
    out->record_rms = m.report.model.record_rms_mm;
    out->nan_off_lid = 0;
    out->lid_on = 0;
    for (size_t k = 0; k < (size_t)m.width * (size_t)m.height; k++) {
        bool has = isfinite(m.lid_X[k]) || isfinite(m.lid_Y[k]) || isfinite(m.lid_Z[k]);
        out->nan_off_lid += m.mask[k] == PDE_WOUND_OUTSIDE && has;
        out->lid_on += has;
    }
    fw_measurement_free(&m);
    fw_scan_free(&s);
    be->close(&dev);
}

static void assert_same(const result *a, const result *b, const char *what)
{
    const double pa[] = {a->m.area_mm2, a->m.volume_mm3, a->m.max_depth_mm, a->m.perimeter_mm,
                         a->m.length_mm, a->m.width_mm, a->model_rms, a->record_rms};
    const double pb[] = {b->m.area_mm2, b->m.volume_mm3, b->m.max_depth_mm, b->m.perimeter_mm,
                         b->m.length_mm, b->m.width_mm, b->model_rms, b->record_rms};
    static const char *const names[] = {"area", "volume", "max depth", "perimeter",
                                        "length", "width", "model rms", "record rms"};
    for (size_t i = 0; i < sizeof pa / sizeof pa[0]; i++) {
        if (!(pa[i] == pb[i])) {
            fail_msg("%s: %s %.9g expected, got %.9g", what, names[i], pa[i], pb[i]);
        }
    }
    if (a->lid_on != b->lid_on) {
        fail_msg("%s: %d lid pixels expected, got %d", what, a->lid_on, b->lid_on);
    }
}

static void test_context_measurements_equal_the_one_shot_ones_in_any_order(void **state)
{
    (void)state;
    fw_measure_opts mo = fw_measure_defaults();
    result once[2], in[4];
    measure(NULL, 0, &mo, &once[0]);
    measure(NULL, 1, &mo, &once[1]);
    fw_ctx *c = fw_ctx_new();
    assert_non_null(c);
    /* bowl, limb, bowl, limb: each after another wound's (a different window) */
    for (int r = 0; r < 4; r++) {
        measure(c, r % 2, &mo, &in[r]);
    }
    fw_ctx_delete(c);
    assert_same(&once[0], &in[0], "bowl-plane, first in the context");
    assert_same(&once[1], &in[1], "limb-ulcer after bowl-plane");
    assert_same(&once[0], &in[2], "bowl-plane after limb-ulcer");
    assert_same(&once[1], &in[3], "limb-ulcer again");
    for (int r = 0; r < 4; r++) {
        if (in[r].nan_off_lid != 0) {
            fail_msg("measurement %d: %d pixels outside the mask have a lid (NaN expected)", r,
                     in[r].nan_off_lid);
        }
    }
    assert_int_equal(once[0].nan_off_lid, 0);
}

static void test_context_memory_is_reused_by_later_measurements(void **state)
{
    (void)state;
    fw_ctx *c = fw_ctx_new();
    assert_non_null(c);
    fw_measure_opts mo = fw_measure_defaults();
    result r;
    measure(c, 1, &mo, &r);
    measure(c, 0, &mo, &r);
    void *held[FW_CTX_NSLOTS];
    size_t bytes[FW_CTX_NSLOTS];
    for (int k = 0; k < FW_CTX_NSLOTS; k++) {
        held[k] = c->buf[k].p;
        bytes[k] = c->buf[k].bytes;
    }
    void *tri = c->tri_work;
    measure(c, 1, &mo, &r);
    measure(c, 0, &mo, &r);
    for (int k = 0; k < FW_CTX_NSLOTS; k++) {
        if (held[k] != c->buf[k].p || bytes[k] != c->buf[k].bytes) {
            fail_msg("slot %d: %zu bytes at %p expected to stay, got %zu at %p", k, bytes[k],
                     held[k], c->buf[k].bytes, c->buf[k].p);
        }
    }
    assert_true(tri == c->tri_work);
    assert_true(c->tri_ready);
    fw_ctx_delete(c);
}

/* capture `which`'s manifest (malloc'd; hal_capture_free and free it) */
static hal_capture *read_capture(int which)
{
    hal_capture *cap = malloc(sizeof *cap);
    assert_non_null(cap);
    char err[512];
    if (hal_capture_read(g_cap[which], cap, err, sizeof err) != 0) {
        free(cap);
        fail_msg("hal_capture_read: %s", err);
    }
    return cap;
}

static void test_triangulator_is_rebuilt_only_for_another_calibration(void **state)
{
    (void)state;
    hal_capture *cap = read_capture(0);
    fw_ctx c;
    fw_ctx_init(&c);
    const pde_tri *t = NULL;
    assert_ok(fw_ctx_tri(&c, &cap->rig, &t));
    assert_true(t == &c.tri);
    c.tri.max_iter = -7; /* a mark a rebuild would overwrite */
    pde_rig same = cap->rig;
    assert_ok(fw_ctx_tri(&c, &same, &t));
    assert_int_equal(c.tri.max_iter, -7);
    pde_rig other = cap->rig;
    other.camera.fx += 1;
    assert_ok(fw_ctx_tri(&c, &other, &t));
    assert_int_not_equal(c.tri.max_iter, -7);
    assert_near(c.tri.cam.fx, other.camera.fx, 0);
    fw_ctx_release(&c);
    hal_capture_free(cap);
    free(cap);
}

/* A one-shot context builds its triangulator in the decoder's workspace (already
 * faulted in, its state stale) when that is large enough, and gets the same points as a
 * triangulator in fresh memory; a workspace too small is left alone. */
static void test_one_shot_triangulator_takes_the_decoders_workspace(void **state)
{
    (void)state;
    hal_capture *cap = read_capture(0);
    const size_t need = pde_tri_workspace_size(&cap->rig);
    assert_true(need > 0);
    fw_ctx fresh, once, small;
    fw_ctx_init(&fresh);
    fw_ctx_init(&once);
    fw_ctx_init(&small);
    once.one_shot = small.one_shot = true;
    void *dec = fw_ctx_buf(&once, FW_CTX_DECODER, need);
    assert_non_null(dec);
    memset(dec, 0xa5, need); /* a finished decoder's state */
    void *tiny = fw_ctx_buf(&small, FW_CTX_DECODER, need / 2);
    assert_non_null(tiny);
    const pde_tri *ta = NULL, *tb = NULL, *tc = NULL;
    assert_ok(fw_ctx_tri(&fresh, &cap->rig, &ta));
    assert_ok(fw_ctx_tri(&once, &cap->rig, &tb));
    assert_ok(fw_ctx_tri(&small, &cap->rig, &tc));
    assert_true(once.tri_work == dec);
    assert_null(once.buf[FW_CTX_DECODER].p);
    assert_true(small.tri_work != tiny);
    assert_true(small.buf[FW_CTX_DECODER].p == tiny);
    /* the same points from a decoder-like column map over the whole image */
    const int w = cap->rig.camera.width, h = cap->rig.camera.height;
    const size_t n = (size_t)w * (size_t)h;
    int32_t *x = malloc(n * sizeof *x);
    pde_real *za = malloc(n * sizeof *za), *zb = malloc(n * sizeof *zb);
    assert_true(x != NULL && za != NULL && zb != NULL);
    for (size_t k = 0; k < n; k++) {
        double col = 0.25 * cap->rig.projector.width + 0.5 * cap->rig.projector.width * (double)(k % (size_t)w) / w;
        x[k] = (int32_t)(col * 65536.0);
    }
    size_t va = 0, vb = 0;
    assert_ok(pde_tri_points_fx(ta, x, NULL, 0, 0.1, NULL, NULL, za, NULL, &va));
    assert_ok(pde_tri_points_fx(tb, x, NULL, 0, 0.1, NULL, NULL, zb, NULL, &vb));
    assert_true(va > n / 2);
    assert_int_equal(va, vb);
    assert_memory_equal(za, zb, n * sizeof *za);
    free(x);
    free(za);
    free(zb);
    fw_ctx_release(&fresh);
    fw_ctx_release(&once);
    fw_ctx_release(&small);
    hal_capture_free(cap);
    free(cap);
}

/* The coarse lid (every 2nd pixel, the default) against the fine solve: the lid is a
 * smooth plate, so the figures agree closely (docs/results.md "Speed" has the suite). */
static void test_coarse_lid_agrees_with_the_fine_solve(void **state)
{
    (void)state;
    for (int which = 0; which < 2; which++) {
        fw_measure_opts fine = fw_measure_defaults(), coarse = fw_measure_defaults();
        fine.lid_step = 1;
        coarse.lid_step = 2;
        result a, b;
        measure(NULL, which, &fine, &a);
        measure(NULL, which, &coarse, &b);
        assert_rel(b.m.area_mm2, a.m.area_mm2, 0.002, 0);
        assert_rel(b.m.volume_mm3, a.m.volume_mm3, 0.015, 0);
        assert_near(b.m.max_depth_mm, a.m.max_depth_mm, 0.05);
        assert_int_equal(b.lid_on, a.lid_on);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_context_measurements_equal_the_one_shot_ones_in_any_order),
        cmocka_unit_test(test_context_memory_is_reused_by_later_measurements),
        cmocka_unit_test(test_triangulator_is_rebuilt_only_for_another_calibration),
        cmocka_unit_test(test_one_shot_triangulator_takes_the_decoders_workspace),
        cmocka_unit_test(test_coarse_lid_agrees_with_the_fine_solve),
    };
    return cmocka_run_group_tests(tests, setup_group, teardown_group);
}
