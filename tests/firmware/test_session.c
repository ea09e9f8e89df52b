/*
 * The capture session over the replay device: every frame reaches the sink in order
 * with its pattern, buffers go back, and each field fault is handled by its policy
 * (skipped, retried, retaken or failed with a reason). The faults come from a small
 * camera wrapper in this file that misbehaves at chosen frames, and from a sink that
 * finds a frame damaged.
 */
#include "testkit.h"
#include "capfix.h"
#include "fw/session.h"
#include "fw/status.h"
#include "hal/backend.h"

#include <string.h>

typedef struct counting_sink {
    int begins, fed;
    int order_ok;
    int last_k;
} counting_sink;

static int cs_begin(void *ctx, const pde_pattern *p, int n)
{
    counting_sink *c = ctx;
    (void)p;
    (void)n;
    c->begins++;
    c->last_k = -1;
    c->fed = 0; /* counted from the latest (re)start */
    return 0;
}

static int cs_feed(void *ctx, const hal_frame *f, int k)
{
    counting_sink *c = ctx;
    if (k != c->last_k + 1 || f->pattern_index != k || f->data == NULL) {
        c->order_ok = 0;
    }
    c->last_k = k;
    c->fed++;
    return 0;
}

/* a wrapper camera: at dequeue number `at`, does `fault` once */
enum fault { NONE, TIMEOUT, AGAIN, CORRUPT, STALE, DUPLICATE, EIO_ONCE, TIMEOUT_ALWAYS, AHEAD, EIO_FROM };
typedef struct faulty {
    hal_camera inner;
    enum fault fault;
    int at, calls, fired;
    hal_frame held;
    int have_held;
} faulty;

static int f_open(void *c, hal_camera_format *w) { faulty *f = c; return f->inner.ops->open(f->inner.ctx, w); }
static int f_exp(void *c, uint32_t e, float g) { faulty *f = c; return f->inner.ops->set_exposure(f->inner.ctx, e, g); }
static int f_start(void *c, int n) { faulty *f = c; return f->inner.ops->start(f->inner.ctx, n); }
static int f_stop(void *c) { faulty *f = c; return f->inner.ops->stop(f->inner.ctx); }
static void f_close(void *c) { faulty *f = c; f->inner.ops->close(f->inner.ctx); }
static int f_requeue(void *c, const hal_frame *fr)
{
    faulty *f = c;
    if (f->have_held && fr->buffer_index == -7) {
        return 0; /* the fake duplicate */
    }
    return f->inner.ops->requeue(f->inner.ctx, fr);
}
static int f_dequeue(void *c, hal_frame *fr, int t)
{
    faulty *f = c;
    int n = f->calls++;
    if (f->fault == TIMEOUT_ALWAYS) {
        return HAL_ETIMEDOUT;
    }
    if (f->fault == EIO_FROM && n >= f->at) {
        return HAL_EIO; /* a device that fails from dequeue `at` on */
    }
    if (n == f->at && !f->fired) {
        f->fired = 1;
        switch (f->fault) {
        case TIMEOUT: return HAL_ETIMEDOUT;
        case AGAIN: return HAL_EAGAIN;
        case EIO_ONCE: return HAL_EIO;
        case DUPLICATE:
            if (f->have_held) {
                *fr = f->held;
                fr->buffer_index = -7;
                return 0;
            }
            break;
        default: break;
        }
    }
    int rc = f->inner.ops->dequeue(f->inner.ctx, fr, t);
    if (rc) {
        return rc;
    }
    if (n == f->at && f->fault == CORRUPT && f->fired == 1) {
        f->fired = 2;
        fr->flags |= HAL_FRAME_ERR_CORRUPT;
    }
    if (n == f->at && f->fault == STALE && f->fired == 1) {
        f->fired = 2;
        fr->pattern_index = fr->pattern_index > 0 ? fr->pattern_index - 1 : 5;
    }
    if (f->fault == AHEAD && fr->pattern_index >= 0) {
        fr->pattern_index += 1; /* a sync off by one frame, every frame */
    }
    f->held = *fr;
    f->have_held = 1;
    return 0;
}
static const hal_camera_ops faulty_ops = {f_open, f_exp, f_start, f_dequeue, f_requeue, f_stop, f_close, NULL, NULL};

typedef struct fixture {
    char *dir;
    hal_device dev;
    const hal_backend *backend;
} fixture;

static int setup(void **state)
{
    fixture *fx = calloc(1, sizeof *fx);
    fx->dir = fx_make(12, NULL);
    if (fx->dir == NULL) {
        return -1;
    }
    char spec[4200], err[256];
    snprintf(spec, sizeof spec, "replay:%s", fx->dir);
    if (hal_device_open(spec, &fx->dev, &fx->backend, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return -1;
    }
    hal_camera_format want = {FX_W, FX_H, HAL_PIX_Y16, FX_BITS};
    if (fx->dev.camera.ops->open(fx->dev.camera.ctx, &want) != 0) {
        return -1;
    }
    *state = fx;
    return 0;
}

static int teardown(void **state)
{
    fixture *fx = *state;
    fx->backend->close(&fx->dev);
    fx_done(fx->dir);
    free(fx);
    return 0;
}

static int run(fixture *fx, enum fault fault, int at, counting_sink *cs, fw_session_stats *st,
               char *err, size_t errlen)
{
    faulty f;
    memset(&f, 0, sizeof f);
    f.inner = fx->dev.camera;
    f.fault = fault;
    f.at = at;
    hal_camera cam = {&faulty_ops, &f};
    memset(cs, 0, sizeof *cs);
    cs->order_ok = 1;
    fw_sink sink = {cs_begin, cs_feed, cs, NULL};
    fw_session_opts o = fw_session_defaults();
    o.nbuffers = 2;
    return fw_session_run(&cam, &fx->dev.projector, fx->dev.patterns, fx->dev.npatterns, &o,
                          &sink, st, err, errlen);
}

static void test_replay_session_feeds_every_frame_in_order(void **state)
{
    fixture *fx = *state;
    counting_sink cs;
    fw_session_stats st;
    char err[256] = "";
    assert_int_equal(run(fx, NONE, -1, &cs, &st, err, sizeof err), 0);
    assert_int_equal(cs.fed, fx->dev.npatterns);
    assert_int_equal(cs.begins, 1);
    assert_true(cs.order_ok);
    assert_int_equal(st.frames_fed, fx->dev.npatterns);
    int64_t t;
    assert_int_equal(fx->dev.projector.ops->shown_at(fx->dev.projector.ctx, 3, &t), 0);
}

static void test_timeout_and_eagain_are_retried(void **state)
{
    fixture *fx = *state;
    counting_sink cs;
    fw_session_stats st;
    char err[256];
    assert_int_equal(run(fx, AGAIN, 4, &cs, &st, err, sizeof err), 0);
    assert_int_equal(st.again, 1);
    assert_int_equal(cs.fed, fx->dev.npatterns);
    /* a replayed capture cannot re-take a frame: after a timeout the next file is the
     * next pattern, which the sync check then names as wrong; either way nothing is
     * fed out of order */
    int rc = run(fx, TIMEOUT, 4, &cs, &st, err, sizeof err);
    assert_int_equal(st.timeouts, 1);
    assert_true(cs.order_ok);
    assert_true(rc == 0 || err[0] != '\0');
}

static void test_duplicate_frame_is_skipped(void **state)
{
    fixture *fx = *state;
    counting_sink cs;
    fw_session_stats st;
    char err[256];
    assert_int_equal(run(fx, DUPLICATE, 5, &cs, &st, err, sizeof err), 0);
    assert_int_equal(st.duplicates_skipped, 1);
    assert_int_equal(cs.fed, fx->dev.npatterns);
    assert_true(cs.order_ok);
}

static void test_frame_of_another_pattern_is_never_fed(void **state)
{
    fixture *fx = *state;
    counting_sink cs;
    fw_session_stats st;
    char err[256] = "";
    int rc = run(fx, STALE, 3, &cs, &st, err, sizeof err);
    assert_true(st.stale_skipped >= 1);
    assert_true(cs.order_ok);
    /* the replayed frame k was consumed as "stale", so the session cannot complete */
    assert_int_not_equal(rc, 0);
    if (strstr(err, "pattern") == NULL) {
        fail_msg("reason '%s' does not name the pattern", err);
    }
}

/* an I/O error loses a frame: the pattern is shown again and taken, in the same
 * sequence (before, the whole sequence restarted) */
static void test_an_io_error_retakes_the_pattern(void **state)
{
    fixture *fx = *state;
    counting_sink cs;
    fw_session_stats st;
    char err[256];
    assert_int_equal(run(fx, EIO_ONCE, 6, &cs, &st, err, sizeof err), 0);
    assert_int_equal(st.retakes, 1);
    assert_int_equal(st.lost_eio, 1);
    assert_int_equal(st.lost_dropped + st.lost_late, 0);
    assert_int_equal(st.patterns_lost, 1);
    assert_int_equal(cs.begins, 1);
    assert_int_equal(cs.fed, fx->dev.npatterns);
    assert_true(cs.order_ok);
}

/* a device that keeps failing: retaken twice (the bound a pattern), then refused with
 * the cause counted */
static void test_lost_frames_past_the_bound_are_refused_naming_the_cause(void **state)
{
    fixture *fx = *state;
    counting_sink cs;
    fw_session_stats st;
    char err[256] = "";
    int rc = run(fx, EIO_FROM, 3, &cs, &st, err, sizeof err);
    assert_int_equal(rc, FW_ELOST);
    assert_int_equal(st.retakes, FW_SESSION_RETAKES_PER_PATTERN);
    assert_int_equal(st.lost_eio, FW_SESSION_RETAKES_PER_PATTERN + 1);
    assert_int_equal(cs.fed, 3);
    assert_true(cs.order_ok);
    char want[128];
    snprintf(want, sizeof want, "1 of %d patterns' frames did not arrive (%d with a device I/O error)",
             fx->dev.npatterns, FW_SESSION_RETAKES_PER_PATTERN + 1);
    if (strstr(err, want) == NULL || strstr(err, "at pattern 3") == NULL ||
        strstr(err, fw_status_message(FW_ELOST)) == NULL || strchr(err, '\n') != NULL) {
        fail_msg("reason '%s' does not name the lost frames (want '%s')", err, want);
    }
}

static void test_dead_camera_fails_with_a_reason(void **state)
{
    fixture *fx = *state;
    counting_sink cs;
    fw_session_stats st;
    char err[256] = "";
    int rc = run(fx, TIMEOUT_ALWAYS, 0, &cs, &st, err, sizeof err);
    assert_int_equal(rc, HAL_ETIMEDOUT);
    assert_int_equal(cs.fed, 0);
    assert_true(strstr(err, "scan again") != NULL);
}

static void test_a_sync_ahead_of_the_projector_is_named_out_of_step(void **state)
{
    fixture *fx = *state;
    counting_sink cs;
    fw_session_stats st;
    char err[256] = "";
    int rc = run(fx, AHEAD, -1, &cs, &st, err, sizeof err);
    assert_int_equal(rc, FW_ESTEP);
    assert_int_equal(cs.fed, 0);
    if (strstr(err, "out of step by +1 frames") == NULL || strstr(err, fw_status_message(FW_ESTEP)) == NULL) {
        fail_msg("reason '%s' does not name the sync's offset", err);
    }
}

/* a sink that finds frame 2's data damaged (as the decode sink's check does) */
static int damaged_feed(void *ctx, const hal_frame *f, int k)
{
    counting_sink *c = ctx;
    if (k == 2) {
        return FW_EDAMAGED;
    }
    return cs_feed(c, f, k);
}

static void test_a_damaged_frame_is_taken_again_or_refused_naming_the_damage(void **state)
{
    fixture *fx = *state;
    counting_sink cs;
    memset(&cs, 0, sizeof cs);
    cs.order_ok = 1;
    fw_sink sink = {cs_begin, damaged_feed, &cs, NULL};
    fw_session_stats st;
    char err[256] = "";
    /* a recording cannot show pattern 2 again: its next frame is pattern 3's */
    int rc = fw_session_run(&fx->dev.camera, &fx->dev.projector, fx->dev.patterns, fx->dev.npatterns,
                            NULL, &sink, &st, err, sizeof err);
    assert_int_equal(rc, FW_EDAMAGED);
    assert_int_equal(st.damaged_retried, 1);
    assert_int_equal(cs.fed, 2);
    assert_true(cs.order_ok);
    if (strstr(err, "pattern 2") == NULL || strstr(err, "noise") == NULL) {
        fail_msg("reason '%s' does not name the damaged frame", err);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_replay_session_feeds_every_frame_in_order, setup, teardown),
        cmocka_unit_test_setup_teardown(test_timeout_and_eagain_are_retried, setup, teardown),
        cmocka_unit_test_setup_teardown(test_duplicate_frame_is_skipped, setup, teardown),
        cmocka_unit_test_setup_teardown(test_frame_of_another_pattern_is_never_fed, setup, teardown),
        cmocka_unit_test_setup_teardown(test_an_io_error_retakes_the_pattern, setup, teardown),
        cmocka_unit_test_setup_teardown(test_lost_frames_past_the_bound_are_refused_naming_the_cause, setup, teardown),
        cmocka_unit_test_setup_teardown(test_dead_camera_fails_with_a_reason, setup, teardown),
        cmocka_unit_test_setup_teardown(test_a_sync_ahead_of_the_projector_is_named_out_of_step, setup, teardown),
        cmocka_unit_test_setup_teardown(test_a_damaged_frame_is_taken_again_or_refused_naming_the_damage, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
