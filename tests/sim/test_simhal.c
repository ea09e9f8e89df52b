/*
 * The simulated camera and projector through the HAL: the camera returns the frame of
 * the pattern the projector shows, in every pixel format, with the device's timeline,
 * buffer rules and physical faults (latency, gamma, exposure); and the "sim" backend of
 * the registry.
 */
#include "testkit.h"

#include <stdlib.h>
#include <string.h>

#include "hal/backend.h"
#include "sim/render.h"
#include "sim/scene.h"
#include "sim/simhal.h"

enum { W = 160, H = 100 };

static void small_scene(sim_scene *sc, const char *name)
{
    assert_int_equal(sim_scene_builtin(name, sc), 0);
    pde_lens *c = &sc->rig.camera;
    c->width = W;
    c->height = H;
    c->fx = c->fy = 175;
    c->cx = 79.5;
    c->cy = 49.5;
    assert_ok(sim_scene_prepare(sc, NULL, 0));
}

typedef struct rig_t {
    sim_scene sc;
    sim_device d;
    hal_camera cam;
    hal_projector proj;
    pde_pattern p[32];
    int n;
} rig_t;

static void open_rig(rig_t *r, int level, hal_pixfmt fmt_want, int nbuf)
{
    small_scene(&r->sc, "bowl-plane");
    sim_optics o;
    sim_optics_level(level, &o);
    assert_ok(sim_device_init(&r->d, &r->sc, &o, 5, NULL, 0));
    r->cam = sim_device_camera(&r->d);
    r->proj = sim_device_projector(&r->d);
    assert_ok(pde_pattern_standard_set(1024, r->p, 32, &r->n));
    assert_ok(r->proj.ops->load(r->proj.ctx, r->p, r->n));
    hal_camera_format f = {0, 0, fmt_want, 10};
    assert_ok(r->cam.ops->open(r->cam.ctx, &f));
    assert_int_equal(f.width, W);
    assert_int_equal(f.height, H);
    assert_ok(r->cam.ops->start(r->cam.ctx, nbuf));
}

static void close_rig(rig_t *r)
{
    r->cam.ops->close(r->cam.ctx);
    r->proj.ops->close(r->proj.ctx);
    sim_device_free(&r->d);
}

static double frame_mean(const hal_frame *f)
{
    double s = 0;
    for (int y = 0; y < f->height; y++) {
        for (int x = 0; x < f->width; x++) {
            s += hal_frame_pixel(f, x, y);
        }
    }
    return s / (f->width * f->height);
}

static void test_camera_returns_the_pattern_the_projector_shows(void **state)
{
    rig_t r;
    open_rig(&r, 0, HAL_PIX_Y16, 2);
    /* the same frames rendered directly */
    sim_optics o;
    sim_optics_level(0, &o);
    sim_renderer *ren = sim_renderer_create(&r.sc, &o, NULL, 0);
    uint16_t *want = malloc(sizeof(uint16_t) * W * H);
    int64_t t_prev = -1;
    for (int k = 0; k < r.n; k++) {
        assert_ok(r.proj.ops->show(r.proj.ctx, k));
        hal_frame f;
        assert_ok(r.cam.ops->dequeue(r.cam.ctx, &f, 1000));
        assert_int_equal(f.pattern_index, k);
        assert_int_equal(f.sequence, (uint32_t)k);
        assert_int_equal(f.bit_depth, 10);
        assert_int_equal(f.black_level, 16);
        if (t_prev >= 0) {
            assert_int_equal(f.timestamp_us - t_prev, r.d.frame_period_us);
        }
        t_prev = f.timestamp_us;
        int64_t shown;
        assert_ok(r.proj.ops->shown_at(r.proj.ctx, k, &shown));
        assert_true(shown <= f.timestamp_us);
        assert_ok(sim_renderer_frame(ren, &r.p[k], 1.0, 0, 0, want));
        for (int y = 0; y < H; y++) {
            for (int x = 0; x < W; x++) {
                if (hal_frame_pixel(&f, x, y) != want[y * W + x]) {
                    fail_msg("pattern %d pixel (%d, %d): %u, rendered %u", k, x, y, hal_frame_pixel(&f, x, y),
                             want[y * W + x]);
                }
            }
        }
        assert_ok(r.cam.ops->requeue(r.cam.ctx, &f));
    }
    /* blanked: ambient only (none at level 0): the black level */
    assert_ok(r.proj.ops->blank(r.proj.ctx));
    hal_frame f;
    assert_ok(r.cam.ops->dequeue(r.cam.ctx, &f, 1000));
    assert_int_equal(f.pattern_index, HAL_PATTERN_UNKNOWN);
    assert_near(frame_mean(&f), 16, 1e-9);
    assert_ok(r.cam.ops->requeue(r.cam.ctx, &f));
    free(want);
    sim_renderer_destroy(ren);
    close_rig(&r);
}

static void test_every_pixel_format_holds_the_same_frame(void **state)
{
    const hal_pixfmt fmts[3] = {HAL_PIX_Y16, HAL_PIX_Y10P, HAL_PIX_Y8};
    uint16_t ref[W * H];
    for (int i = 0; i < 3; i++) {
        rig_t r;
        open_rig(&r, 0, fmts[i], 1);
        assert_ok(r.proj.ops->show(r.proj.ctx, 0));
        hal_frame f;
        assert_ok(r.cam.ops->dequeue(r.cam.ctx, &f, 1000));
        assert_int_equal(f.format, fmts[i]);
        assert_int_equal(f.stride, (int)hal_row_bytes(fmts[i], W));
        for (int y = 0; y < H; y++) {
            for (int x = 0; x < W; x++) {
                uint16_t v = hal_frame_pixel(&f, x, y);
                if (i == 0) {
                    ref[y * W + x] = v;
                } else if (fmts[i] == HAL_PIX_Y8) {
                    assert_int_equal(v, ref[y * W + x] >> 2);
                } else {
                    assert_int_equal(v, ref[y * W + x]);
                }
            }
        }
        if (fmts[i] == HAL_PIX_Y8) {
            assert_int_equal(f.bit_depth, 8);
            assert_int_equal(f.black_level, 4);
        }
        assert_ok(r.cam.ops->requeue(r.cam.ctx, &f));
        close_rig(&r);
    }
}

static void test_buffer_and_state_rules(void **state)
{
    rig_t r;
    open_rig(&r, 0, HAL_PIX_Y16, 2);
    assert_ok(r.proj.ops->show(r.proj.ctx, 0));
    hal_frame a, b, c;
    assert_ok(r.cam.ops->dequeue(r.cam.ctx, &a, 1000));
    assert_ok(r.cam.ops->dequeue(r.cam.ctx, &b, 1000));
    /* both buffers lent: nothing can come */
    int64_t t0 = r.d.now_us;
    assert_int_equal(r.cam.ops->dequeue(r.cam.ctx, &c, 50), HAL_ETIMEDOUT);
    assert_int_equal(r.d.now_us - t0, 50000);
    assert_int_equal(r.cam.ops->dequeue(r.cam.ctx, &c, 0), HAL_EAGAIN);
    assert_ok(r.cam.ops->requeue(r.cam.ctx, &a));
    assert_int_equal(r.cam.ops->requeue(r.cam.ctx, &a), HAL_EINVAL);
    /* a frame that cannot be ready within a short timeout */
    assert_int_equal(r.cam.ops->dequeue(r.cam.ctx, &c, 1), HAL_ETIMEDOUT);
    assert_ok(r.cam.ops->dequeue(r.cam.ctx, &c, 1000));
    assert_int_equal(c.sequence, 2);
    assert_ok(r.cam.ops->requeue(r.cam.ctx, &b));
    assert_ok(r.cam.ops->requeue(r.cam.ctx, &c));
    /* states */
    assert_int_equal(r.cam.ops->start(r.cam.ctx, 2), HAL_EBUSY);
    assert_int_equal(r.proj.ops->show(r.proj.ctx, 99), HAL_EINVAL);
    int64_t t;
    assert_int_equal(r.proj.ops->shown_at(r.proj.ctx, 5, &t), HAL_ESTATE);
    assert_ok(r.cam.ops->stop(r.cam.ctx));
    assert_int_equal(r.cam.ops->dequeue(r.cam.ctx, &c, 10), HAL_ESTATE);
    assert_int_equal(r.cam.ops->set_exposure(r.cam.ctx, 0, 1.0f), HAL_EINVAL);
    pde_pattern bad = {PDE_PATTERN_GRAY, PDE_AXIS_X, 12, false, 0, 0, 0};
    assert_int_equal(r.proj.ops->load(r.proj.ctx, &bad, 1), HAL_EINVAL);
    close_rig(&r);
}

static void test_latency_gamma_and_exposure_knobs(void **state)
{
    rig_t r;
    open_rig(&r, 0, HAL_PIX_Y16, 2);
    sim_device_knobs k;
    memset(&k, 0, sizeof k);
    k.latency_frames = 1;
    sim_device_set_knobs(&r.d, &k);
    /* with latency 1 the frame after show(k) shows image k - 1 (the sync still says k) */
    assert_ok(r.proj.ops->show(r.proj.ctx, 0)); /* white */
    hal_frame f;
    assert_ok(r.cam.ops->dequeue(r.cam.ctx, &f, 1000));
    assert_int_equal(f.pattern_index, 0);
    assert_near(frame_mean(&f), 16, 1e-9); /* nothing shown yet */
    assert_ok(r.cam.ops->requeue(r.cam.ctx, &f));
    assert_ok(r.proj.ops->show(r.proj.ctx, 1)); /* black */
    assert_ok(r.cam.ops->dequeue(r.cam.ctx, &f, 1000));
    assert_int_equal(f.pattern_index, 1);
    double white_mean = frame_mean(&f);
    assert_true(white_mean > 300); /* still white */
    assert_ok(r.cam.ops->requeue(r.cam.ctx, &f));
    /* exposure doubles the signal, and saturates */
    k.latency_frames = 0;
    k.exposure_gain = 3.0;
    sim_device_set_knobs(&r.d, &k);
    assert_ok(r.proj.ops->show(r.proj.ctx, 0));
    assert_ok(r.cam.ops->dequeue(r.cam.ctx, &f, 1000));
    double m2 = frame_mean(&f);
    assert_true(m2 > 1.8 * (white_mean - 16) + 16);
    long sat = 0;
    for (int y = 0; y < H; y++) {
        for (int x = 0; x < W; x++) {
            sat += hal_frame_pixel(&f, x, y) == 1023;
        }
    }
    assert_true(sat > W * H / 4);
    assert_ok(r.cam.ops->requeue(r.cam.ctx, &f));
    /* a wrong gamma changes the phase frames only */
    uint16_t lin[W * H];
    k.exposure_gain = 1.0;
    for (int pass = 0; pass < 2; pass++) {
        k.gamma = pass == 0 ? 1.0 : 1.4;
        sim_device_set_knobs(&r.d, &k);
        assert_ok(r.proj.ops->show(r.proj.ctx, r.n - 1));
        assert_ok(r.cam.ops->dequeue(r.cam.ctx, &f, 1000));
        long darker = 0;
        for (int y = 0; y < H; y++) {
            for (int x = 0; x < W; x++) {
                uint16_t v = hal_frame_pixel(&f, x, y);
                if (pass == 0) {
                    lin[y * W + x] = v;
                } else {
                    assert_true(v <= lin[y * W + x]);
                    darker += v + 3 < lin[y * W + x];
                }
            }
        }
        if (pass == 1) {
            assert_true(darker > W * H / 4);
        }
        assert_ok(r.cam.ops->requeue(r.cam.ctx, &f));
    }
    close_rig(&r);
}

static void test_drift_moves_the_scene_between_frames(void **state)
{
    rig_t r;
    open_rig(&r, 0, HAL_PIX_Y16, 2);
    sim_device_knobs k;
    memset(&k, 0, sizeof k);
    k.drift_mm_s[0] = 100.0; /* 1.7 mm per frame */
    sim_device_set_knobs(&r.d, &k);
    double cx[2];
    for (int i = 0; i < 2; i++) {
        assert_ok(r.proj.ops->show(r.proj.ctx, 0));
        hal_frame f;
        assert_ok(r.cam.ops->dequeue(r.cam.ctx, &f, 1000));
        /* the wound's centroid in the geometry the frame was rendered from */
        const sim_geom *g = sim_renderer_geom(r.d.rend);
        double s = 0, n = 0;
        for (int p = 0; p < W * H; p++) {
            if (g->flags[p] & SIM_PX_WOUND) {
                s += p % W;
                n++;
            }
        }
        cx[i] = s / n;
        assert_ok(r.cam.ops->requeue(r.cam.ctx, &f));
    }
    assert_near(cx[1] - cx[0], 175.0 * 100.0 * 0.016667 / 150.0, 0.5);
    close_rig(&r);
}

static void test_sim_backend_opens_by_name(void **state)
{
    hal_device dev;
    const hal_backend *b = NULL;
    char err[256] = "";
    assert_non_null(hal_backend_find("sim"));
    if (hal_device_open("sim:bowl-plane,noise=1,seed=3,dup=@1", &dev, &b, err, sizeof err) != 0) {
        fail_msg("open: %s", err);
    }
    assert_string_equal(b->name, "sim");
    assert_non_null(dev.rig);
    assert_int_equal(dev.black_level, 16);
    pde_pattern p[32];
    int n;
    assert_ok(pde_pattern_standard_set(1024, p, 32, &n));
    assert_ok(dev.projector.ops->load(dev.projector.ctx, p, n));
    hal_camera_format f = {0, 0, HAL_PIX_Y16, 10};
    assert_ok(dev.camera.ops->open(dev.camera.ctx, &f));
    assert_int_equal(f.width, 1280);
    assert_ok(dev.camera.ops->start(dev.camera.ctx, 2));
    uint32_t seq[3];
    for (int k = 0; k < 3; k++) {
        assert_ok(dev.projector.ops->show(dev.projector.ctx, 0));
        hal_frame fr;
        assert_ok(dev.camera.ops->dequeue(dev.camera.ctx, &fr, 1000));
        seq[k] = fr.sequence;
        assert_ok(dev.camera.ops->requeue(dev.camera.ctx, &fr));
    }
    assert_int_equal(seq[1], seq[2]); /* the duplicate */
    assert_int_equal(dev.clock.ops->now_us(dev.clock.ctx) > 0, 1);
    dev.camera.ops->close(dev.camera.ctx);
    b->close(&dev);
    const char *bad[] = {"sim:", "sim:nowhere", "sim:plane,noise=9", "sim:plane,drop=3", "sim:plane,oops"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        err[0] = '\0';
        if (hal_device_open(bad[i], &dev, &b, err, sizeof err) == 0) {
            fail_msg("'%s' opened", bad[i]);
        }
        assert_true(strlen(err) > 5);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_camera_returns_the_pattern_the_projector_shows),
        cmocka_unit_test(test_every_pixel_format_holds_the_same_frame),
        cmocka_unit_test(test_buffer_and_state_rules),
        cmocka_unit_test(test_latency_gamma_and_exposure_knobs),
        cmocka_unit_test(test_drift_moves_the_scene_between_frames),
        cmocka_unit_test(test_sim_backend_opens_by_name),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
