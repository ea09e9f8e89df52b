/*
 * The fault wrapper: each knob does what it says and the counts show it, around a
 * counting camera defined here (so any backend), around the simulated camera, and
 * around the replay of a recorded capture.
 */
#include "testkit.h"

#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "hal/capture.h"
#include "sim/export.h"
#include "sim/fault.h"
#include "sim/scene.h"
#include "sim/simhal.h"

/* ---- a counting camera: frame n has pixel (x, y) = (7 n + x + 3 y) mod 1024 ----------- */

enum { CW = 64, CH = 48, CBUF = 4 };

typedef struct counter {
    uint8_t buf[CBUF][CW * CH * 2];
    bool lent[CBUF];
    uint32_t seq;
    int started;
    int requeued;
} counter;

static uint16_t counter_value(uint32_t n, int x, int y)
{
    return (uint16_t)((7u * n + (unsigned)x + 3u * (unsigned)y) % 1024u);
}

static int c_open(void *ctx, hal_camera_format *f)
{
    (void)ctx;
    f->width = CW;
    f->height = CH;
    f->format = HAL_PIX_Y16;
    f->bit_depth = 10;
    return 0;
}
static int c_exp(void *ctx, uint32_t us, float g)
{
    (void)ctx;
    (void)us;
    (void)g;
    return 0;
}
static int c_start(void *ctx, int n)
{
    counter *c = ctx;
    c->started = n;
    return 0;
}
static int c_dequeue(void *ctx, hal_frame *f, int timeout_ms)
{
    counter *c = ctx;
    (void)timeout_ms;
    int s = -1;
    for (int i = 0; i < CBUF; i++) {
        if (!c->lent[i]) {
            s = i;
            break;
        }
    }
    if (s < 0) {
        return HAL_ETIMEDOUT;
    }
    uint32_t n = c->seq++;
    uint16_t px[CW * CH];
    for (int y = 0; y < CH; y++) {
        for (int x = 0; x < CW; x++) {
            px[y * CW + x] = counter_value(n, x, y);
        }
    }
    sim_frame_pack(c->buf[s], HAL_PIX_Y16, CW, CH, px);
    c->lent[s] = true;
    memset(f, 0, sizeof *f);
    f->data = c->buf[s];
    f->size = sizeof c->buf[s];
    f->width = CW;
    f->height = CH;
    f->stride = CW * 2;
    f->format = HAL_PIX_Y16;
    f->bit_depth = 10;
    f->black_level = 16;
    f->sequence = n;
    f->timestamp_us = (int64_t)n * 1000;
    f->pattern_index = (int)(n % 20);
    f->buffer_index = s;
    return 0;
}
static int c_requeue(void *ctx, const hal_frame *f)
{
    counter *c = ctx;
    if (f->buffer_index < 0 || f->buffer_index >= CBUF || !c->lent[f->buffer_index]) {
        return HAL_EINVAL;
    }
    c->lent[f->buffer_index] = false;
    c->requeued++;
    return 0;
}
static int c_stop(void *ctx)
{
    (void)ctx;
    return 0;
}
static void c_close(void *ctx)
{
    (void)ctx;
}
static const hal_camera_ops counter_ops = {c_open, c_exp, c_start, c_dequeue, c_requeue, c_stop, c_close, NULL, NULL};

static counter g_counter;

static void setup_wrapper(sim_fault *f, const char *spec, uint64_t seed)
{
    memset(&g_counter, 0, sizeof g_counter);
    sim_fault_config c;
    sim_fault_config_none(&c);
    c.seed = seed;
    char err[256];
    if (sim_fault_parse(&c, spec, err, sizeof err) != 0) {
        fail_msg("parse '%s': %s", spec, err);
    }
    hal_camera inner = {&counter_ops, &g_counter};
    sim_fault_init(f, inner, &c);
    hal_camera_format fmt = {0, 0, HAL_PIX_Y16, 10};
    assert_ok(sim_fault_ops.open(f, &fmt));
    assert_ok(sim_fault_ops.start(f, CBUF));
}

/* does frame data equal the counting camera's frame n? */
static bool is_counter_frame(const hal_frame *fr, uint32_t n)
{
    for (int y = 0; y < CH; y++) {
        for (int x = 0; x < CW; x++) {
            if (hal_frame_pixel(fr, x, y) != counter_value(n, x, y)) {
                return false;
            }
        }
    }
    return true;
}

static void test_without_faults_frames_pass_through_untouched(void **state)
{
    sim_fault f;
    setup_wrapper(&f, "", 1);
    for (uint32_t n = 0; n < 50; n++) {
        hal_frame fr;
        assert_ok(sim_fault_ops.dequeue(&f, &fr, 100));
        assert_int_equal(fr.sequence, n);
        assert_true(fr.data == g_counter.buf[fr.buffer_index]); /* no copy */
        assert_true(is_counter_frame(&fr, n));
        assert_int_equal(fr.flags, 0);
        assert_ok(sim_fault_ops.requeue(&f, &fr));
    }
    assert_int_equal(f.counts.delivered, 50);
    assert_int_equal(f.counts.dropped + f.counts.corrupted + f.counts.eio, 0);
    sim_fault_free(&f);
}

static void test_dropped_frames_leave_gaps_and_are_counted(void **state)
{
    sim_fault f;
    setup_wrapper(&f, "drop=0.25", 3);
    uint32_t last = 0;
    unsigned long gaps = 0, flagged = 0, lost = 0;
    for (int k = 0; k < 400; k++) {
        hal_frame fr;
        assert_ok(sim_fault_ops.dequeue(&f, &fr, 100));
        if (k > 0 && fr.sequence != last + 1) {
            gaps++;
            lost += fr.sequence - last - 1;
            assert_true(fr.flags & HAL_FRAME_ERR_DROPPED);
        }
        flagged += (fr.flags & HAL_FRAME_ERR_DROPPED) != 0;
        assert_true(is_counter_frame(&fr, fr.sequence));
        last = fr.sequence;
        assert_ok(sim_fault_ops.requeue(&f, &fr));
    }
    assert_int_equal(lost, f.counts.dropped);
    assert_int_equal(flagged, gaps);
    assert_in_range(f.counts.dropped, 90, 180); /* 25% of ~530 frames taken */
    assert_int_equal(f.counts.delivered, 400);
    assert_int_equal(g_counter.requeued, 400 + (int)f.counts.dropped);
    sim_fault_free(&f);
    /* the same seed drops the same frames */
    sim_fault g;
    setup_wrapper(&g, "drop=0.25", 3);
    for (int k = 0; k < 400; k++) {
        hal_frame fr;
        assert_ok(sim_fault_ops.dequeue(&g, &fr, 100));
        sim_fault_ops.requeue(&g, &fr);
    }
    assert_int_equal(g.counts.dropped, f.counts.dropped);
    sim_fault_free(&g);
}

static void test_duplicate_repeats_one_frame(void **state)
{
    sim_fault f;
    setup_wrapper(&f, "dup=@5", 1);
    uint32_t seqs[12];
    for (int k = 0; k < 12; k++) {
        hal_frame fr;
        assert_ok(sim_fault_ops.dequeue(&f, &fr, 100));
        seqs[k] = fr.sequence;
        assert_true(is_counter_frame(&fr, fr.sequence));
        assert_ok(sim_fault_ops.requeue(&f, &fr));
    }
    assert_int_equal(seqs[5], 5);
    assert_int_equal(seqs[6], 5);
    assert_int_equal(seqs[7], 6);
    assert_int_equal(f.counts.duplicated, 1);
    assert_int_equal(f.counts.delivered, 12);
    sim_fault_free(&f);
}

static void test_corrupt_damages_a_band_silently_and_buffer_error_flags_it(void **state)
{
    sim_fault f;
    setup_wrapper(&f, "corrupt=%10,buferr=@3", 2);
    int corrupted_seen = 0, flagged = 0;
    for (int k = 0; k < 40; k++) {
        hal_frame fr;
        assert_ok(sim_fault_ops.dequeue(&f, &fr, 100));
        bool intact = is_counter_frame(&fr, fr.sequence);
        if ((k + 1) % 10 == 0) {
            assert_false(intact);
            assert_false(fr.flags & HAL_FRAME_ERR_CORRUPT);
            corrupted_seen++;
        } else if (k == 3) {
            assert_false(intact);
            assert_true(fr.flags & HAL_FRAME_ERR_CORRUPT);
            flagged++;
        } else {
            assert_true(intact);
        }
        /* a damaged band, not everything: most rows are still right */
        int good_rows = 0;
        for (int y = 0; y < CH; y++) {
            bool row_ok = true;
            for (int x = 0; x < CW; x++) {
                row_ok = row_ok && hal_frame_pixel(&fr, x, y) == counter_value(fr.sequence, x, y);
            }
            good_rows += row_ok;
        }
        assert_true(good_rows >= CH - 64);
        assert_true(hal_frame_pixel(&fr, 0, 0) < 1024);
        assert_ok(sim_fault_ops.requeue(&f, &fr));
    }
    assert_int_equal(f.counts.corrupted, 4);
    assert_int_equal(corrupted_seen, 4);
    assert_int_equal(f.counts.buf_error, 1);
    assert_int_equal(flagged, 1);
    sim_fault_free(&f);
}

static void test_late_frames_are_shifted_and_flagged(void **state)
{
    sim_fault f;
    setup_wrapper(&f, "late=@2+%5,late_us=5000", 1);
    for (int k = 0; k < 10; k++) {
        hal_frame fr;
        assert_ok(sim_fault_ops.dequeue(&f, &fr, 100));
        bool late = k == 2 || k == 4 || k == 9;
        assert_int_equal(fr.timestamp_us, (int64_t)fr.sequence * 1000 + (late ? 5000 : 0));
        assert_int_equal((fr.flags & HAL_FRAME_ERR_LATE) != 0, late);
        assert_ok(sim_fault_ops.requeue(&f, &fr));
    }
    assert_int_equal(f.counts.late, 3);
    sim_fault_free(&f);
}

static void test_call_errors_return_codes_without_losing_frames(void **state)
{
    sim_fault f;
    setup_wrapper(&f, "eagain=@1,eintr=@3,timeout=%5", 1);
    int codes[12];
    uint32_t next = 0;
    for (int k = 0; k < 12; k++) {
        hal_frame fr;
        codes[k] = sim_fault_ops.dequeue(&f, &fr, 100);
        if (codes[k] == 0) {
            assert_int_equal(fr.sequence, next); /* nothing was lost */
            next++;
            assert_ok(sim_fault_ops.requeue(&f, &fr));
        }
    }
    assert_int_equal(codes[1], HAL_EAGAIN);
    assert_int_equal(codes[3], HAL_EINTR);
    assert_int_equal(codes[4], HAL_ETIMEDOUT);
    assert_int_equal(codes[9], HAL_ETIMEDOUT);
    assert_int_equal(codes[0], 0);
    assert_int_equal(f.counts.eagain, 1);
    assert_int_equal(f.counts.eintr, 1);
    assert_int_equal(f.counts.timeouts, 2);
    assert_int_equal(f.counts.delivered, 8);
    sim_fault_free(&f);
}

static void test_eio_loses_the_frame(void **state)
{
    sim_fault f;
    setup_wrapper(&f, "eio=@4", 1);
    uint32_t seen[8];
    int n = 0;
    for (int k = 0; k < 9; k++) {
        hal_frame fr;
        int rc = sim_fault_ops.dequeue(&f, &fr, 100);
        if (k == 4) {
            assert_int_equal(rc, HAL_EIO);
            continue;
        }
        assert_ok(rc);
        seen[n++] = fr.sequence;
        assert_ok(sim_fault_ops.requeue(&f, &fr));
    }
    assert_int_equal(seen[3], 3);
    assert_int_equal(seen[4], 5);
    assert_int_equal(f.counts.eio, 1);
    sim_fault_free(&f);
}

static void test_sync_gamma_gain_and_shift(void **state)
{
    sim_fault f;
    setup_wrapper(&f, "sync=1", 1);
    for (int k = 0; k < 5; k++) {
        hal_frame fr;
        assert_ok(sim_fault_ops.dequeue(&f, &fr, 100));
        assert_int_equal(fr.pattern_index, (int)(fr.sequence % 20) + 1);
        sim_fault_ops.requeue(&f, &fr);
    }
    assert_int_equal(f.counts.sync_shifted, 5);
    sim_fault_free(&f);

    setup_wrapper(&f, "gamma=1.5", 1);
    hal_frame fr;
    assert_ok(sim_fault_ops.dequeue(&f, &fr, 100));
    for (int x = 0; x < CW; x += 5) {
        double v = counter_value(0, x, 7), want = v > 16 ? 16 + 1007 * pow((v - 16) / 1007, 1.5) : v;
        assert_near(hal_frame_pixel(&fr, x, 7), want, 0.5 + 1e-9);
    }
    sim_fault_ops.requeue(&f, &fr);
    assert_int_equal(f.counts.gamma, 1);
    sim_fault_free(&f);

    setup_wrapper(&f, "gain=4", 1);
    for (int k = 0; k < 40; k++) {
        assert_ok(sim_fault_ops.dequeue(&f, &fr, 100));
        sim_fault_ops.requeue(&f, &fr);
    }
    assert_ok(sim_fault_ops.dequeue(&f, &fr, 100));
    assert_int_equal(fr.sequence, 40);
    long clipped = 0;
    for (int y = 0; y < CH; y++) {
        for (int x = 0; x < CW; x++) {
            double v = counter_value(40, x, y), want = v > 16 ? fmin(1023, 16 + 4 * (v - 16)) : v;
            assert_near(hal_frame_pixel(&fr, x, y), want, 0.5 + 1e-9);
            clipped += hal_frame_pixel(&fr, x, y) == 1023;
        }
    }
    assert_true(clipped > 0);
    sim_fault_ops.requeue(&f, &fr);
    assert_int_equal(f.counts.saturated, 41);
    sim_fault_free(&f);

    /* motion: frame n is moved n * (2, 0) px: pixel (x, y) shows (x - 2n, y) */
    setup_wrapper(&f, "shift=2/0", 1);
    for (uint32_t n = 0; n < 4; n++) {
        assert_ok(sim_fault_ops.dequeue(&f, &fr, 100));
        int x = 40;
        assert_int_equal(hal_frame_pixel(&fr, x, 10), counter_value(n, x - 2 * (int)n, 10));
        sim_fault_ops.requeue(&f, &fr);
    }
    assert_int_equal(f.counts.shifted, 3); /* frame 0 is not moved */
    sim_fault_free(&f);
}

static void test_own_buffers_are_recycled(void **state)
{
    sim_fault f;
    setup_wrapper(&f, "corrupt=1,dup=0.3", 9);
    for (int k = 0; k < 300; k++) {
        hal_frame fr[2];
        assert_ok(sim_fault_ops.dequeue(&f, &fr[0], 100));
        assert_ok(sim_fault_ops.dequeue(&f, &fr[1], 100));
        assert_ok(sim_fault_ops.requeue(&f, &fr[0]));
        assert_ok(sim_fault_ops.requeue(&f, &fr[1]));
        assert_int_equal(sim_fault_ops.requeue(&f, &fr[1]), HAL_EINVAL); /* twice */
    }
    assert_true(f.counts.duplicated > 50);
    sim_fault_free(&f);
}

static void test_parse_refuses_bad_specs(void **state)
{
    const char *bad[] = {"drop", "drop=2", "dup=@-1", "corrupt=%0", "sync=x", "gamma=0", "shift=1",
                         "wobble=1", "late_us=0", "eio=0.1+q"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        sim_fault_config c;
        sim_fault_config_none(&c);
        char err[256] = "";
        if (sim_fault_parse(&c, bad[i], err, sizeof err) == 0) {
            fail_msg("'%s' accepted", bad[i]);
        }
        assert_true(strlen(err) > 5);
    }
}

/* ---- around the simulated device and around a replayed capture ------------------------------------ */

static void small_scene(sim_scene *sc)
{
    sim_scene_builtin("bowl-plane", sc);
    pde_lens *c = &sc->rig.camera;
    c->width = 160;
    c->height = 100;
    c->fx = c->fy = 175;
    c->cx = 79.5;
    c->cy = 49.5;
    assert_ok(sim_scene_prepare(sc, NULL, 0));
}

static void test_wrapped_sim_camera_reports_shifted_sync(void **state)
{
    sim_scene sc;
    small_scene(&sc);
    sim_optics o;
    sim_optics_level(0, &o);
    sim_device d;
    assert_ok(sim_device_init(&d, &sc, &o, 1, NULL, 0));
    pde_pattern p[18];
    int n;
    assert_ok(pde_pattern_standard_set(1024, p, 18, &n));
    hal_projector proj = sim_device_projector(&d);
    assert_ok(proj.ops->load(proj.ctx, p, n));
    sim_fault_config c;
    sim_fault_config_none(&c);
    c.sync_offset = -1;
    c.drop.at = 2;
    sim_fault f;
    sim_fault_init(&f, sim_device_camera(&d), &c);
    hal_camera cam = sim_fault_camera(&f);
    hal_camera_format fmt = {0, 0, HAL_PIX_Y16, 10};
    assert_ok(cam.ops->open(cam.ctx, &fmt));
    assert_ok(cam.ops->start(cam.ctx, 2));
    for (int k = 0; k < 5; k++) {
        assert_ok(proj.ops->show(proj.ctx, k));
        hal_frame fr;
        assert_ok(cam.ops->dequeue(cam.ctx, &fr, 1000));
        assert_int_equal(fr.pattern_index, k - 1);
        /* the drop at the third frame shows as a gap */
        assert_int_equal((fr.flags & HAL_FRAME_ERR_DROPPED) != 0, k == 2);
        assert_int_equal(fr.sequence, (uint32_t)(k >= 2 ? k + 1 : k));
        assert_ok(cam.ops->requeue(cam.ctx, &fr));
    }
    assert_int_equal(f.counts.dropped, 1);
    assert_int_equal(f.counts.sync_shifted, 5);
    cam.ops->close(cam.ctx);
    sim_fault_free(&f);
    sim_device_free(&d);
}

static void test_wrapped_replay_of_a_capture(void **state)
{
    sim_scene sc;
    small_scene(&sc);
    sim_optics o;
    sim_optics_level(1, &o);
    char dir[] = "/tmp/woundsim-fault-XXXXXX";
    assert_non_null(mkdtemp(dir));
    sim_export_opts x;
    sim_export_defaults(&x);
    char err[512];
    if (sim_export_capture(&sc, &o, &x, dir, NULL, err, sizeof err) != 0) {
        fail_msg("export: %s", err);
    }
    hal_capture *cap = calloc(1, sizeof *cap);
    if (hal_capture_read(dir, cap, err, sizeof err) != 0) {
        fail_msg("read: %s", err);
    }
    hal_replay *rp = calloc(1, sizeof *rp);
    hal_replay_init(rp, cap);
    sim_fault_config c;
    sim_fault_config_none(&c);
    c.duplicate.at = 1;
    c.corrupt.at = 4;
    sim_fault f;
    hal_camera inner = {&hal_replay_ops, rp};
    sim_fault_init(&f, inner, &c);
    hal_camera cam = sim_fault_camera(&f);
    hal_camera_format fmt = {0, 0, HAL_PIX_Y16, 10};
    assert_ok(cam.ops->open(cam.ctx, &fmt));
    assert_ok(cam.ops->start(cam.ctx, 2));
    int got = 0, last = -1, dups = 0;
    uint16_t *px = malloc(sizeof(uint16_t) * 160 * 100);
    for (;;) {
        hal_frame fr;
        int rc = cam.ops->dequeue(cam.ctx, &fr, 100);
        if (rc == HAL_EEND) {
            break;
        }
        assert_ok(rc);
        dups += fr.pattern_index == last;
        last = fr.pattern_index;
        /* untouched frames equal the files */
        assert_ok(hal_capture_load_frame(cap, fr.pattern_index, px, err, sizeof err));
        bool same = true;
        for (int y = 0; y < 100; y++) {
            for (int xx = 0; xx < 160; xx++) {
                same = same && hal_frame_pixel(&fr, xx, y) == px[y * 160 + xx];
            }
        }
        assert_int_equal(same, fr.pattern_index != 4);
        got++;
        assert_ok(cam.ops->requeue(cam.ctx, &fr));
    }
    assert_int_equal(got, cap->nframes + 1);
    assert_int_equal(dups, 1);
    assert_int_equal(f.counts.duplicated, 1);
    assert_int_equal(f.counts.corrupted, 1);
    cam.ops->close(cam.ctx);
    sim_fault_free(&f);
    free(px);
    hal_capture_free(cap);
    free(cap);
    free(rp);
    char cmd[256];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    assert_int_equal(system(cmd), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_without_faults_frames_pass_through_untouched),
        cmocka_unit_test(test_dropped_frames_leave_gaps_and_are_counted),
        cmocka_unit_test(test_duplicate_repeats_one_frame),
        cmocka_unit_test(test_corrupt_damages_a_band_silently_and_buffer_error_flags_it),
        cmocka_unit_test(test_late_frames_are_shifted_and_flagged),
        cmocka_unit_test(test_call_errors_return_codes_without_losing_frames),
        cmocka_unit_test(test_eio_loses_the_frame),
        cmocka_unit_test(test_sync_gamma_gain_and_shift),
        cmocka_unit_test(test_own_buffers_are_recycled),
        cmocka_unit_test(test_parse_refuses_bad_specs),
        cmocka_unit_test(test_wrapped_sim_camera_reports_shifted_sync),
        cmocka_unit_test(test_wrapped_replay_of_a_capture),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
