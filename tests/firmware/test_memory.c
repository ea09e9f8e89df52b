/*
 * The persistent context's memory contract (fw/ctx.h): in the steady state a
 * measurement allocates nothing, from frames arriving from an in-memory device (a
 * host-sim capture preloaded once) to the finished report struct. malloc, calloc,
 * realloc, free and the aligned allocators are interposed here (forwarded to glibc's
 * __libc_* entry points) and counted over a second and a third measurement; any call
 * fails the test, with the sizes and callers of the first few. Again with the context's
 * thread pool (2 threads: the scan's bands on it), which allocates nothing once started.
 *
 * And the context's stage scratch: two live stages never share a slot (the check
 * fires when they would).
 */
#include "testkit.h"
#include "fw/ctx.h"
#include "fw/measure.h"
#include "fw/scan.h"
#include "hal/backend.h"
#include "hal/capture.h"
#include "sim/export.h"
#include "sim/render.h"
#include "sim/scene.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* ---- the interposer ------------------------------------------------------------------- */

#if defined(__SANITIZE_ADDRESS__)
#define COUNTING 0 /* the sanitizer owns malloc */
#else
#define COUNTING 1
#endif

enum { NLOG = 16 };
static volatile int g_counting;
static long g_calls;
static struct { const char *what; size_t bytes; void *caller; } g_log[NLOG];

#if COUNTING
static void note(const char *what, size_t bytes, void *caller)
{
    if (g_counting) {
        if (g_calls < NLOG) {
            g_log[g_calls].what = what;
            g_log[g_calls].bytes = bytes;
            g_log[g_calls].caller = caller;
        }
        g_calls++;
    }
}

extern void *__libc_malloc(size_t);
extern void *__libc_calloc(size_t, size_t);
extern void *__libc_realloc(void *, size_t);
extern void *__libc_memalign(size_t, size_t);
extern void __libc_free(void *);

void *malloc(size_t n)
{
    note("malloc", n, __builtin_return_address(0));
    return __libc_malloc(n);
}

void *calloc(size_t n, size_t m)
{
    note("calloc", n * m, __builtin_return_address(0));
    return __libc_calloc(n, m);
}

void *realloc(void *p, size_t n)
{
    note("realloc", n, __builtin_return_address(0));
    return __libc_realloc(p, n);
}

void free(void *p)
{
    if (p != NULL) {
        note("free", 0, __builtin_return_address(0));
    }
    __libc_free(p);
}

void *aligned_alloc(size_t align, size_t n)
{
    note("aligned_alloc", n, __builtin_return_address(0));
    return __libc_memalign(align, n);
}

void *memalign(size_t align, size_t n)
{
    note("memalign", n, __builtin_return_address(0));
    return __libc_memalign(align, n);
}

int posix_memalign(void **out, size_t align, size_t n)
{
    note("posix_memalign", n, __builtin_return_address(0));
    void *p = __libc_memalign(align, n);
    if (p == NULL) {
        return 12;
    }
    *out = p;
    return 0;
}
#endif

/* ---- an in-memory device: a capture's frames preloaded once ------------------------------ */

typedef struct memdev {
    hal_capture cap;
    uint16_t *frames;        /* nframes x width x height, loaded once */
    pde_pattern patterns[HAL_CAPTURE_MAX_FRAMES];
    int next, lent;
    bool streaming;
    int shown;
    int64_t shown_at[HAL_CAPTURE_MAX_FRAMES];
} memdev;

static int cam_open(void *ctx, hal_camera_format *want)
{
    memdev *d = ctx;
    want->width = d->cap.width;
    want->height = d->cap.height;
    want->format = HAL_PIX_Y16;
    want->bit_depth = d->cap.bit_depth;
    return 0;
}

static int cam_exposure(void *ctx, uint32_t us, float gain)
{
    (void)ctx;
    (void)us;
    (void)gain;
    return 0;
}

static int cam_start(void *ctx, int nbuffers)
{
    memdev *d = ctx;
    (void)nbuffers;
    d->next = 0;
    d->lent = -1;
    d->streaming = true;
    return 0;
}

static int cam_dequeue(void *ctx, hal_frame *f, int timeout_ms)
{
    memdev *d = ctx;
    (void)timeout_ms;
    if (!d->streaming) {
        return HAL_ESTATE;
    }
    if (d->next >= d->cap.nframes) {
        return HAL_EEND;
    }
    size_t n = (size_t)d->cap.width * (size_t)d->cap.height;
    int k = d->next++;
    memset(f, 0, sizeof *f);
    f->data = (const uint8_t *)(d->frames + (size_t)k * n);
    f->size = n * sizeof(uint16_t);
    f->width = d->cap.width;
    f->height = d->cap.height;
    f->stride = d->cap.width * (int)sizeof(uint16_t);
    f->format = HAL_PIX_Y16;
    f->bit_depth = d->cap.bit_depth;
    f->black_level = d->cap.black_level;
    f->sequence = (uint32_t)k;
    f->timestamp_us = hal_clock_monotonic_ops.now_us(NULL);
    f->pattern_index = k;
    f->buffer_index = k;
    d->lent = k;
    return 0;
}

static int cam_requeue(void *ctx, const hal_frame *f)
{
    (void)f;
    ((memdev *)ctx)->lent = -1;
    return 0;
}

static int cam_stop(void *ctx)
{
    ((memdev *)ctx)->streaming = false;
    return 0;
}

static void cam_close(void *ctx)
{
    (void)ctx;
}

static const hal_camera_ops mem_camera = {cam_open, cam_exposure, cam_start, cam_dequeue,
                                          cam_requeue, cam_stop, cam_close, NULL, NULL};

static int proj_load(void *ctx, const pde_pattern *p, int count)
{
    memdev *d = ctx;
    (void)p;
    d->shown = -1;
    for (int i = 0; i < count && i < HAL_CAPTURE_MAX_FRAMES; i++) {
        d->shown_at[i] = -1;
    }
    return 0;
}

static int proj_show(void *ctx, int k)
{
    memdev *d = ctx;
    d->shown = k;
    d->shown_at[k] = hal_clock_monotonic_ops.now_us(NULL);
    return 0;
}

static int proj_blank(void *ctx)
{
    ((memdev *)ctx)->shown = -1;
    return 0;
}

static int proj_shown_at(void *ctx, int k, int64_t *t)
{
    memdev *d = ctx;
    if (k < 0 || k >= HAL_CAPTURE_MAX_FRAMES || d->shown_at[k] < 0) {
        return HAL_ESTATE;
    }
    *t = d->shown_at[k];
    return 0;
}

static void proj_close(void *ctx)
{
    (void)ctx;
}

static const hal_projector_ops mem_projector = {proj_load, proj_show, proj_blank, proj_shown_at,
                                                proj_close};

static memdev g_dev;
static char g_dir[64];

static int setup_group(void **state)
{
    (void)state;
    snprintf(g_dir, sizeof g_dir, "/tmp/test_memory.XXXXXX");
    if (mkdtemp(g_dir) == NULL) {
        return -1;
    }
    sim_scene sc;
    char err[512], cap[128];
    if (sim_scene_builtin("limb-ulcer", &sc) != 0 || sim_scene_prepare(&sc, err, sizeof err) != 0) {
        return -1;
    }
    sim_optics o;
    sim_optics_level(2, &o);
    sim_export_opts x;
    sim_export_defaults(&x);
    x.photo = false;
    snprintf(cap, sizeof cap, "%s/limb-ulcer", g_dir);
    if (sim_export_capture(&sc, &o, &x, cap, NULL, err, sizeof err) != 0) {
        fprintf(stderr, "test_memory: %s\n", err);
        return -1;
    }
    hal_capture_init(&g_dev.cap);
    if (hal_capture_read(cap, &g_dev.cap, err, sizeof err) != 0) {
        fprintf(stderr, "test_memory: %s\n", err);
        return -1;
    }
    size_t n = (size_t)g_dev.cap.width * (size_t)g_dev.cap.height;
    g_dev.frames = malloc((size_t)g_dev.cap.nframes * n * sizeof(uint16_t));
    if (g_dev.frames == NULL) {
        return -1;
    }
    for (int k = 0; k < g_dev.cap.nframes; k++) {
        g_dev.patterns[k] = g_dev.cap.frames[k].pattern;
        if (hal_capture_load_frame(&g_dev.cap, k, g_dev.frames + (size_t)k * n, err, sizeof err) != 0) {
            fprintf(stderr, "test_memory: %s\n", err);
            return -1;
        }
    }
    return 0;
}

static int teardown_group(void **state)
{
    (void)state;
    free(g_dev.frames);
    hal_capture_free(&g_dev.cap);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
    return system(cmd) == 0 ? 0 : -1;
}

static hal_device device(void)
{
    hal_device dev;
    memset(&dev, 0, sizeof dev);
    dev.camera.ops = &mem_camera;
    dev.camera.ctx = &g_dev;
    dev.projector.ops = &mem_projector;
    dev.projector.ctx = &g_dev;
    dev.clock.ops = &hal_clock_monotonic_ops;
    dev.patterns = g_dev.patterns;
    dev.npatterns = g_dev.cap.nframes;
    dev.rig = &g_dev.cap.rig;
    dev.black_level = g_dev.cap.black_level;
    dev.capture = &g_dev.cap;
    return dev;
}

/* One measurement in c, frames to report; the figures into *out. */
static void measure(fw_ctx *c, const fw_measure_opts *mo, fw_report *out)
{
    hal_device dev = device();
    char err[512] = "";
    fw_scan s;
    fw_measurement m;
    int rc = fw_scan_run_in(c, &dev, NULL, &s, err, sizeof err);
    if (rc == 0) {
        rc = fw_measure_in(c, &s, dev.capture, mo, &m, err, sizeof err);
        if (rc == 0) {
            *out = m.report;
            fw_measurement_free(&m);
        }
    }
    fw_scan_free(&s);
    if (rc != 0) {
        g_counting = 0;
        fail_msg("measurement: %s", err);
    }
}

static void expect_no_allocation(fw_ctx *c, const fw_measure_opts *mo, const char *what,
                                 bool grow_expected)
{
    fw_report first, r2, r3;
    g_calls = 0;
    g_counting = 1;
    measure(c, mo, &first); /* the context grows to what this capture needs */
    g_counting = 0;
    long grow = g_calls;
    print_message("%s: %ld allocator calls in the first measurement\n", what, grow);
    if (grow_expected && grow == 0) {
        fail_msg("%s: the interposer saw no allocation while the context grew", what);
    }
    g_calls = 0;
    g_counting = 1;
    measure(c, mo, &r2);
    measure(c, mo, &r3);
    g_counting = 0;
    for (long i = 0; i < g_calls && i < NLOG; i++) {
        print_message("  %s: %s(%zu) from %p\n", what, g_log[i].what, g_log[i].bytes, g_log[i].caller);
    }
    if (g_calls != 0) {
        fail_msg("%s: %ld allocator calls over the second and third measurements", what, g_calls);
    }
    for (int i = 0; i < PDE_METRIC_COUNT; i++) {
        assert_true(pde_metric_get(&r2.m, i) == pde_metric_get(&first.m, i));
        assert_true(pde_metric_get(&r3.m, i) == pde_metric_get(&first.m, i));
    }
    assert_true(r3.model.record_rms_mm == first.model.record_rms_mm);
    print_message("%s: area %.2f mm2, volume %.1f mm3, no allocation in the steady state\n", what,
                  first.m.area_mm2, first.m.volume_mm3);
}

static void test_steady_state_measurement_allocates_nothing(void **state)
{
    (void)state;
    if (!COUNTING) {
        print_message("test_memory: the sanitizer owns malloc; not counted\n");
        return;
    }
    fw_ctx *c = fw_ctx_new();
    assert_non_null(c);
    fw_measure_opts mo = fw_measure_defaults();
    expect_no_allocation(c, &mo, "outline", true);
    fw_measure_opts am = fw_measure_defaults();
    am.auto_margin = true;
    expect_no_allocation(c, &am, "auto margin", false);
    /* with the context's pool (started once, here): the bands' runs allocate nothing */
    assert_int_equal(fw_ctx_threads(c, 2), 0);
    expect_no_allocation(c, &mo, "outline, 2 threads", false);
    fw_ctx_delete(c);
}

static void test_two_live_stages_never_share_a_slot(void **state)
{
    (void)state;
    fw_ctx *c = fw_ctx_new();
    assert_non_null(c);
    void *a = fw_ctx_scratch(c, FW_STAGE_FILL, FW_CTX_SOLVER, 1000);
    assert_non_null(a);
    assert_int_equal(c->clashes, 0);
    /* the same stage again: the same slot, grown */
    assert_non_null(fw_ctx_scratch(c, FW_STAGE_FILL, FW_CTX_SOLVER, 4000));
    /* another stage while the first is live: refused, and counted */
    assert_null(fw_ctx_scratch(c, FW_STAGE_LID, FW_CTX_SOLVER, 100));
    assert_int_equal(c->clashes, 1);
    assert_int_equal(c->clash_slot, FW_CTX_SOLVER);
    assert_int_equal(c->clash_stage, FW_STAGE_LID);
    assert_int_equal(c->clash_owner, FW_STAGE_FILL);
    /* once the first has ended, the slot is the second's */
    fw_ctx_end(c, FW_STAGE_FILL);
    assert_non_null(fw_ctx_scratch(c, FW_STAGE_LID, FW_CTX_SOLVER, 100));
    fw_ctx_end(c, FW_STAGE_LID);
    fw_ctx_delete(c);
    /* and a whole measurement passes the check */
    c = fw_ctx_new();
    fw_report r;
    fw_measure_opts mo = fw_measure_defaults();
    measure(c, &mo, &r);
    measure(c, &mo, &r);
    assert_int_equal(c->clashes, 0);
    fw_ctx_delete(c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_steady_state_measurement_allocates_nothing),
        cmocka_unit_test(test_two_live_stages_never_share_a_slot),
    };
    return cmocka_run_group_tests(tests, setup_group, teardown_group);
}
