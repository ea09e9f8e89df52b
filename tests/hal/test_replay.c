/* The replay camera: a capture played through the HAL camera operations delivers every
 * frame in order with its pattern index, then HAL_EEND; it lends at most n buffers,
 * packs frames in the requested format and refuses operations out of order. */
#include "testkit.h"
#include "capfix.h"

/* A capture at a bit depth (frames, manifest); the directory is returned. */
static char *make_at_depth(int bits, int nframes, hal_capture **out)
{
    char *dir = fx_mkdtemp();
    hal_capture *c = malloc(sizeof *c);
    fx_fill(c, nframes);
    c->bit_depth = bits;
    c->black_level = bits > 8 ? 64 : 4;
    char err[256] = "";
    int e = fx_write_files(dir, c);
    if (e == 0) e = hal_capture_write_manifest(dir, c, err, sizeof err);
    if (e) fail_msg("make_at_depth(%d): %d %s", bits, e, err);
    hal_capture_free(c);
    hal_capture_init(c);
    e = hal_capture_read(dir, c, err, sizeof err);
    if (e) fail_msg("make_at_depth(%d): read %d %s", bits, e, err);
    *out = c;
    return dir;
}

static void done(char *dir, hal_capture *c)
{
    hal_capture_free(c);
    free(c);
    fx_done(dir);
}

static void expect_pixels(const hal_frame *f, int k, int bits)
{
    uint16_t want[FX_W * FX_H];
    fx_frame_pixels(k, bits, want);
    for (int j = 0; j < FX_H; j++) {
        for (int i = 0; i < FX_W; i++) {
            uint16_t got = hal_frame_pixel(f, i, j);
            if (got != want[j * FX_W + i]) {
                fail_msg("frame %d pixel (%d, %d): expected %u, got %u", k, i, j, want[j * FX_W + i], got);
            }
        }
    }
}

static void test_replay_delivers_every_frame_with_its_pattern_index_then_end(void **state)
{
    hal_capture *c;
    char *dir = make_at_depth(10, 22, &c);
    hal_replay r;
    hal_replay_init(&r, c);
    const hal_camera cam = {&hal_replay_ops, &r};
    hal_camera_format want = {1280, 800, HAL_PIX_Y16, 10};
    assert_ok(cam.ops->open(cam.ctx, &want));
    assert_int_equal(want.width, FX_W);
    assert_int_equal(want.height, FX_H);
    assert_int_equal(want.format, HAL_PIX_Y16);
    assert_int_equal(want.bit_depth, 10);
    assert_ok(cam.ops->set_exposure(cam.ctx, 4000, 1.0f));
    assert_ok(cam.ops->start(cam.ctx, 2));
    for (int k = 0; k < c->nframes; k++) {
        hal_frame f;
        int rc = cam.ops->dequeue(cam.ctx, &f, 100);
        if (rc) fail_msg("frame %d: dequeue returned %d (%s)", k, rc, r.err);
        assert_int_equal(f.pattern_index, k);
        assert_int_equal(f.sequence, (uint32_t)k);
        assert_int_equal(f.timestamp_us, llround(c->frames[k].t_us));
        assert_int_equal(f.width, FX_W);
        assert_int_equal(f.height, FX_H);
        assert_int_equal(f.stride, 2 * FX_W);
        assert_int_equal(f.size, (size_t)(2 * FX_W * FX_H));
        assert_int_equal(f.format, HAL_PIX_Y16);
        assert_int_equal(f.bit_depth, 10);
        assert_int_equal(f.black_level, 64);
        assert_int_equal(f.flags, 0u);
        expect_pixels(&f, k, 10);
        assert_ok(cam.ops->requeue(cam.ctx, &f));
    }
    hal_frame f;
    assert_int_equal(cam.ops->dequeue(cam.ctx, &f, 100), HAL_EEND);
    assert_int_equal(cam.ops->dequeue(cam.ctx, &f, 0), HAL_EEND);
    assert_ok(cam.ops->stop(cam.ctx));
    cam.ops->close(cam.ctx);
    done(dir, c);
}

static void test_replay_lends_at_most_nbuffers_frames(void **state)
{
    hal_capture *c;
    char *dir = make_at_depth(10, 8, &c);
    hal_replay r;
    hal_replay_init(&r, c);
    hal_camera_format want = {0, 0, HAL_PIX_Y16, 10};
    assert_ok(hal_replay_ops.open(&r, &want));
    assert_ok(hal_replay_ops.start(&r, 3));
    hal_frame f[4];
    for (int k = 0; k < 3; k++) assert_ok(hal_replay_ops.dequeue(&r, &f[k], 0));
    assert_int_equal(hal_replay_ops.dequeue(&r, &f[3], 0), HAL_ESTATE);
    /* the lent frames are separate buffers that keep their content */
    assert_true(f[0].data != f[1].data && f[1].data != f[2].data && f[0].data != f[2].data);
    for (int k = 0; k < 3; k++) expect_pixels(&f[k], k, 10);
    assert_ok(hal_replay_ops.requeue(&r, &f[1]));
    assert_int_equal(hal_replay_ops.requeue(&r, &f[1]), HAL_EINVAL); /* not lent any more */
    hal_frame forged = f[0];
    forged.buffer_index = 7;
    assert_int_equal(hal_replay_ops.requeue(&r, &forged), HAL_EINVAL);
    assert_ok(hal_replay_ops.dequeue(&r, &f[3], 0));
    assert_int_equal(f[3].pattern_index, 3);
    assert_int_equal(f[3].buffer_index, f[1].buffer_index); /* the freed one */
    expect_pixels(&f[3], 3, 10);
    expect_pixels(&f[0], 0, 10);
    assert_int_equal(hal_replay_ops.dequeue(&r, &f[1], 0), HAL_ESTATE);
    hal_replay_ops.close(&r);
    done(dir, c);
}

static void test_replay_packs_frames_in_the_requested_format(void **state)
{
    struct { int bits; hal_pixfmt want, got; } cases[] = {
        {10, HAL_PIX_Y10P, HAL_PIX_Y10P}, {10, HAL_PIX_Y8, HAL_PIX_Y16},
        {10, HAL_PIX_Y12P, HAL_PIX_Y16},  {12, HAL_PIX_Y12P, HAL_PIX_Y12P},
        {8, HAL_PIX_Y16, HAL_PIX_Y16},    {8, HAL_PIX_Y10P, HAL_PIX_Y8},
        {16, HAL_PIX_Y16, HAL_PIX_Y16},   {16, (hal_pixfmt)0, HAL_PIX_Y16},
    };
    for (size_t t = 0; t < sizeof cases / sizeof cases[0]; t++) {
        hal_capture *c;
        char *dir = make_at_depth(cases[t].bits, 3, &c);
        hal_replay r;
        hal_replay_init(&r, c);
        hal_camera_format want = {0, 0, cases[t].want, cases[t].bits};
        assert_ok(hal_replay_ops.open(&r, &want));
        if (want.format != cases[t].got) {
            fail_msg("%d bits, asked for format %d: expected %d, granted %d", cases[t].bits,
                     cases[t].want, cases[t].got, want.format);
        }
        assert_ok(hal_replay_ops.start(&r, 1));
        for (int k = 0; k < 3; k++) {
            hal_frame f;
            assert_ok(hal_replay_ops.dequeue(&r, &f, 0));
            assert_int_equal(f.format, cases[t].got);
            assert_int_equal(f.stride, (int)hal_row_bytes(cases[t].got, FX_W));
            assert_int_equal(f.bit_depth, cases[t].bits);
            expect_pixels(&f, k, cases[t].bits);
            assert_ok(hal_replay_ops.requeue(&r, &f));
        }
        hal_replay_ops.close(&r);
        done(dir, c);
    }
}

static void test_replay_refuses_operations_out_of_order(void **state)
{
    hal_replay r;
    hal_replay_init(&r, NULL);
    hal_camera_format want = {0, 0, HAL_PIX_Y16, 10};
    assert_int_equal(hal_replay_ops.open(&r, &want), HAL_ENODEV);

    hal_capture *c;
    char *dir = make_at_depth(10, 3, &c);
    hal_replay_init(&r, c);
    hal_frame f;
    assert_int_equal(hal_replay_ops.set_exposure(&r, 1000, 1.0f), HAL_ESTATE);
    assert_int_equal(hal_replay_ops.start(&r, 2), HAL_ESTATE);
    assert_int_equal(hal_replay_ops.dequeue(&r, &f, 0), HAL_ESTATE);
    assert_int_equal(hal_replay_ops.stop(&r), HAL_ESTATE);
    assert_ok(hal_replay_ops.open(&r, &want));
    assert_int_equal(hal_replay_ops.open(&r, &want), HAL_EBUSY);
    assert_int_equal(hal_replay_ops.set_exposure(&r, 1000, NAN), HAL_EINVAL);
    assert_int_equal(hal_replay_ops.set_exposure(&r, 1000, -1.0f), HAL_EINVAL);
    assert_int_equal(hal_replay_ops.dequeue(&r, &f, 0), HAL_ESTATE);
    assert_int_equal(hal_replay_ops.requeue(&r, &f), HAL_ESTATE);
    assert_int_equal(hal_replay_ops.start(&r, 0), HAL_EINVAL);
    assert_int_equal(hal_replay_ops.start(&r, HAL_REPLAY_MAX_BUFFERS + 1), HAL_EINVAL);
    assert_ok(hal_replay_ops.start(&r, 2));
    assert_int_equal(hal_replay_ops.start(&r, 2), HAL_EBUSY);
    assert_int_equal(hal_replay_ops.dequeue(&r, NULL, 0), HAL_EINVAL);
    assert_int_equal(hal_replay_ops.requeue(&r, NULL), HAL_EINVAL);
    /* a restart replays from the first frame */
    assert_ok(hal_replay_ops.dequeue(&r, &f, 0));
    assert_ok(hal_replay_ops.dequeue(&r, &f, 0));
    assert_int_equal(f.pattern_index, 1);
    assert_ok(hal_replay_ops.stop(&r));
    assert_ok(hal_replay_ops.start(&r, 2));
    assert_ok(hal_replay_ops.dequeue(&r, &f, 0));
    assert_int_equal(f.pattern_index, 0);
    hal_replay_ops.close(&r);
    hal_replay_ops.close(&r); /* twice is harmless */
    /* an invalid capture is refused at open */
    c->bit_depth = 20;
    hal_replay_init(&r, c);
    assert_int_equal(hal_replay_ops.open(&r, &want), HAL_EFORMAT);
    assert_non_null(strstr(r.err, "sensor.bit_depth"));
    c->bit_depth = 10;
    done(dir, c);
}

static void test_replay_reports_a_frame_file_that_went_bad(void **state)
{
    hal_capture *c;
    char *dir = make_at_depth(10, 5, &c);
    char p[4400];
    snprintf(p, sizeof p, "%s/frame_002.pgm", dir);
    unlink(p);
    hal_replay r;
    hal_replay_init(&r, c);
    hal_camera_format want = {0, 0, HAL_PIX_Y16, 10};
    assert_ok(hal_replay_ops.open(&r, &want));
    assert_ok(hal_replay_ops.start(&r, 2));
    hal_frame f;
    for (int k = 0; k < 2; k++) {
        assert_ok(hal_replay_ops.dequeue(&r, &f, 0));
        assert_ok(hal_replay_ops.requeue(&r, &f));
    }
    int rc = hal_replay_ops.dequeue(&r, &f, 0);
    if (rc != HAL_EIO || !strstr(r.err, "frames[2].file") || !strstr(r.err, "frame_002.pgm")) {
        fail_msg("missing frame 2: expected HAL_EIO naming frames[2].file, got %d: %s", rc, r.err);
    }
    assert_ok(hal_replay_ops.dequeue(&r, &f, 0)); /* the sequence goes on */
    assert_int_equal(f.pattern_index, 3);
    hal_replay_ops.close(&r);
    done(dir, c);
}

static void test_replay_lends_unread_frames_without_opening_their_files(void **state)
{
    (void)state;
    hal_capture *c;
    char *dir = make_at_depth(10, 5, &c);
    char p[4400];
    snprintf(p, sizeof p, "%s/frame_002.pgm", dir);
    unlink(p); /* an unread frame's file is never opened: its loss goes unnoticed */
    hal_replay r;
    hal_replay_init(&r, c);
    hal_camera_format want = {0, 0, HAL_PIX_Y16, 10};
    assert_int_equal(hal_replay_ops.set_unread(&r, true), HAL_ESTATE); /* not open */
    assert_ok(hal_replay_ops.open(&r, &want));
    assert_ok(hal_replay_ops.start(&r, 2));
    hal_frame f;
    for (int k = 0; k < 5; k++) {
        assert_ok(hal_replay_ops.set_unread(&r, k == 2 || k == 3));
        int rc = hal_replay_ops.dequeue(&r, &f, 0);
        if (rc) fail_msg("frame %d: dequeue returned %d (%s)", k, rc, r.err);
        assert_int_equal(f.pattern_index, k);
        assert_int_equal(f.sequence, (uint32_t)k);
        assert_int_equal(f.width, FX_W);
        assert_int_equal(f.height, FX_H);
        assert_int_equal(f.timestamp_us, llround(c->frames[k].t_us));
        if (k == 2 || k == 3) {
            assert_null(f.data);
            assert_int_equal(f.size, 0);
        } else {
            expect_pixels(&f, k, 10);
        }
        assert_ok(hal_replay_ops.requeue(&r, &f));
    }
    /* start reads every frame again: the missing file is reported */
    assert_ok(hal_replay_ops.set_unread(&r, true));
    assert_ok(hal_replay_ops.stop(&r));
    assert_ok(hal_replay_ops.start(&r, 2));
    for (int k = 0; k < 2; k++) {
        assert_ok(hal_replay_ops.dequeue(&r, &f, 0));
        assert_non_null(f.data);
        assert_ok(hal_replay_ops.requeue(&r, &f));
    }
    assert_int_equal(hal_replay_ops.dequeue(&r, &f, 0), HAL_EIO);
    hal_replay_ops.close(&r);
    done(dir, c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_replay_delivers_every_frame_with_its_pattern_index_then_end),
        cmocka_unit_test(test_replay_lends_at_most_nbuffers_frames),
        cmocka_unit_test(test_replay_packs_frames_in_the_requested_format),
        cmocka_unit_test(test_replay_refuses_operations_out_of_order),
        cmocka_unit_test(test_replay_reports_a_frame_file_that_went_bad),
        cmocka_unit_test(test_replay_lends_unread_frames_without_opening_their_files),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
