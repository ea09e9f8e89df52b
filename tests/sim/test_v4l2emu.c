/*
 * The production V4L2 backend end to end against the emulated driver (sim/v4l2emu.h):
 * "v4l2emu:SCENE" measures exactly what "sim:SCENE" does (bit for bit, in every format
 * that carries the sensor's bits); the driver's ioctl contract; buffers lent in place
 * (the decoder's frames are the driver's mmap'ed memory); the table of driver faults,
 * each either giving the fault-free figures within the accuracy targets or refused with
 * a message naming the fault, never other numbers; and the projector latency measured
 * by calibrate-latency at 0 to 3 frames and used by the session.
 */
#include "testkit.h"
#include "fw/hw.h"
#include "fw/measure.h"
#include "fw/scan.h"
#include "hal/v4l2.h"
#include "sim/v4l2emu.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include <linux/videodev2.h>

/* bowl-plane at half the camera's resolution (a scene file over the built-in scene,
 * written by the group setup): the same wound, a quarter of the pixels to render */
static char g_dir[64], g_scene[128];

static int setup_group(void **state)
{
    snprintf(g_dir, sizeof g_dir, "/tmp/wsv4l2emu-XXXXXX");
    if (mkdtemp(g_dir) == NULL) {
        return -1;
    }
    snprintf(g_scene, sizeof g_scene, "%s/bowl-half.json", g_dir);
    FILE *f = fopen(g_scene, "w");
    if (f == NULL) {
        return -1;
    }
    fprintf(f, "{\"builtin\": \"bowl-plane\", \"calibration\": {\"camera\": {\"width\": 640, "
               "\"height\": 400, \"fx\": 700, \"fy\": 700, \"cx\": 319.5, \"cy\": 199.5}}}\n");
    return fclose(f) == 0 ? 0 : -1;
}

/* "BACKEND:<the scene>[,OPTIONS]" */
static const char *spec_of(const char *backend, const char *opts)
{
    static char buf[4][256];
    static int next;
    char *b = buf[next++ % 4];
    snprintf(b, 256, "%s:%s%s%s", backend, g_scene, opts[0] ? "," : "", opts);
    return b;
}

typedef struct run {
    int rc;
    char err[512];
    fw_metrics m;
    int32_t *x_q16;     /* decoded columns, malloc'ed (NULL when refused) */
    size_t n;
    unsigned long fired[SIM_V4L2EMU_NFAULTS];
    int retakes, retries, again;
} run;

/* Opens spec through fw_hw (the firmware's path: sync, latency), scans and measures. */
static run measure(const char *spec, double latency_us)
{
    run r;
    memset(&r, 0, sizeof r);
    fw_hw h;
    fw_hw_init(&h);
    h.latency_us = latency_us;
    r.rc = fw_hw_open(&h, spec, r.err, sizeof r.err);
    if (r.rc) {
        return r;
    }
    fw_scan s;
    fw_scan_opts so = fw_hw_scan_opts(&h);
    r.rc = fw_scan_run(&h.dev, &so, &s, r.err, sizeof r.err);
    if (r.rc == 0) {
        r.n = (size_t)s.width * (size_t)s.height;
        r.x_q16 = malloc(r.n * sizeof *r.x_q16);
        memcpy(r.x_q16, s.x_q16, r.n * sizeof *r.x_q16);
        r.retakes = s.session.retakes;
        r.retries = s.session.corrupt_retried + s.session.timeouts;
        r.again = s.session.again;
        fw_measure_opts mo = fw_measure_defaults();
        fw_measurement m;
        memset(&m, 0, sizeof m);
        r.rc = fw_measure(&s, h.dev.capture, &mo, &m, r.err, sizeof r.err);
        r.m = m.report.m;
        fw_measurement_free(&m);
        fw_scan_free(&s);
    }
    const sim_v4l2emu *e = sim_v4l2emu_of(h.backend, &h.dev);
    if (e != NULL) {
        memcpy(r.fired, e->fired, sizeof r.fired);
    }
    fw_hw_close(&h);
    return r;
}

static void run_free(run *r)
{
    free(r->x_q16);
    r->x_q16 = NULL;
}

static run g_sim, g_emu;
static bool g_have;

static void baseline(void)
{
    if (!g_have) {
        g_sim = measure(spec_of("sim", ""), -1);
        g_emu = measure(spec_of("v4l2emu", ""), -1);
        g_have = true;
    }
    if (g_sim.rc) {
        fail_msg("sim: %s", g_sim.err);
    }
    if (g_emu.rc) {
        fail_msg("v4l2emu: %s", g_emu.err);
    }
}

static void assert_identical(const run *a, const run *b, const char *what)
{
    if (a->rc || b->rc) {
        fail_msg("%s: refused: %s / %s", what, a->err, b->err);
    }
    if (memcmp(&a->m, &b->m, sizeof a->m) != 0) {
        fail_msg("%s: area %.6f vs %.6f, volume %.6f vs %.6f: the figures differ", what, a->m.area_mm2,
                 b->m.area_mm2, a->m.volume_mm3, b->m.volume_mm3);
    }
    assert_int_equal(a->n, b->n);
    assert_memory_equal(a->x_q16, b->x_q16, a->n * sizeof *a->x_q16);
}

/* the accuracy targets (area 2%, volume 5%, max depth 0.2 mm, perimeter 2%, length and
 * width 0.5 mm) applied between two measurements of the same scene */
static void assert_within_targets(const fw_metrics *got, const fw_metrics *want, const char *what)
{
    const double a = fabs(got->area_mm2 - want->area_mm2) / want->area_mm2;
    const double v = fabs(got->volume_mm3 - want->volume_mm3) / want->volume_mm3;
    const double d = fabs(got->max_depth_mm - want->max_depth_mm);
    const double p = fabs(got->perimeter_mm - want->perimeter_mm) / want->perimeter_mm;
    const double l = fabs(got->length_mm - want->length_mm), w = fabs(got->width_mm - want->width_mm);
    if (!(a <= 0.02 && v <= 0.05 && d <= 0.2 && p <= 0.02 && l <= 0.5 && w <= 0.5)) {
        fail_msg("%s: off the fault-free figures beyond the targets: area %.2f%%, volume %.2f%%, "
                 "max depth %.3f mm, perimeter %.2f%%, length %.3f, width %.3f mm", what, 100 * a,
                 100 * v, d, 100 * p, l, w);
    }
}

static void test_v4l2emu_figures_are_identical_to_sim(void **state)
{
    baseline();
    assert_identical(&g_sim, &g_emu, "v4l2emu vs sim");
    /* Y10P carries the same 10 bits packed, with the simulator's options passed through */
    run a = measure(spec_of("sim", "seed=3,noise=1"), -1);
    run b = measure(spec_of("v4l2emu", "seed=3,noise=1,fmt=Y10P"), -1);
    assert_identical(&a, &b, "seed=3,noise=1,fmt=Y10P");
    run_free(&a);
    run_free(&b);
}

static void test_v4l2emu_8_bit_grey_and_yuyv_luma_agree(void **state)
{
    baseline();
    run g = measure(spec_of("v4l2emu", "fmt=GREY"), -1);
    run y = measure(spec_of("v4l2emu", "fmt=YUYV"), -1);
    assert_identical(&g, &y, "YUYV's luma vs GREY"); /* the same 8 bits, read in place */
    assert_within_targets(&g.m, &g_emu.m, "GREY vs the 10-bit capture");
    run_free(&g);
    run_free(&y);
}

static void test_v4l2emu_buffer_negotiation_changes_nothing(void **state)
{
    baseline();
    run less = measure(spec_of("v4l2emu", "grant=1"), -1); /* fewer than the session's 4 */
    assert_identical(&g_emu, &less, "grant=1");
    run more = measure(spec_of("v4l2emu", "grant_min=8"), -1); /* more */
    assert_identical(&g_emu, &more, "grant_min=8");
    run_free(&less);
    run_free(&more);
}

/* ---- the ioctl contract ----------------------------------------------------------------- */

static void test_v4l2emu_ioctl_contract(void **state)
{
    hal_device dev;
    const hal_backend *b;
    char err[256];
    assert_ok(hal_device_open(spec_of("v4l2emu", "grant_min=3"), &dev, &b, err, sizeof err));
    const sim_v4l2emu *ce = sim_v4l2emu_of(b, &dev);
    assert_non_null(ce);
    sim_v4l2emu *e = (sim_v4l2emu *)ce;
    hal_sys sys = sim_v4l2emu_sys(e);
    assert_int_equal(sys.ops->open(e, "/dev/video0", O_RDWR), -1);
    assert_int_equal(errno, ENOENT);
    int fd = sys.ops->open(e, SIM_V4L2EMU_PATH, O_RDWR);
    assert_int_equal(fd, SIM_V4L2EMU_FD);
    assert_int_equal(sys.ops->open(e, SIM_V4L2EMU_PATH, O_RDWR), -1);
    assert_int_equal(errno, EBUSY);
    struct v4l2_capability cap;
    assert_ok(sys.ops->ioctl(e, fd, VIDIOC_QUERYCAP, &cap));
    assert_string_equal((const char *)cap.driver, "v4l2emu");
    assert_true(cap.device_caps & V4L2_CAP_STREAMING);
    uint32_t want[] = {V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_Y10, v4l2_fourcc('Y', '1', '0', 'P'), V4L2_PIX_FMT_YUYV};
    for (uint32_t i = 0; i < 5; i++) {
        struct v4l2_fmtdesc d = {.index = i, .type = V4L2_BUF_TYPE_VIDEO_CAPTURE};
        int r = sys.ops->ioctl(e, fd, VIDIOC_ENUM_FMT, &d);
        if (i < 4) {
            assert_ok(r);
            assert_int_equal(d.pixelformat, want[i]);
        } else {
            assert_int_equal(r, -1);
            assert_int_equal(errno, EINVAL);
        }
    }
    struct v4l2_format f = {.type = V4L2_BUF_TYPE_VIDEO_CAPTURE};
    f.fmt.pix.pixelformat = V4L2_PIX_FMT_RGB24; /* not offered: the default */
    assert_ok(sys.ops->ioctl(e, fd, VIDIOC_TRY_FMT, &f));
    assert_int_equal(f.fmt.pix.pixelformat, V4L2_PIX_FMT_GREY);
    f.fmt.pix.pixelformat = V4L2_PIX_FMT_YUYV;
    assert_ok(sys.ops->ioctl(e, fd, VIDIOC_S_FMT, &f));
    assert_int_equal(f.fmt.pix.bytesperline % 8, 0);
    assert_true(f.fmt.pix.bytesperline >= 2 * f.fmt.pix.width);
    struct v4l2_requestbuffers rb = {.count = 1, .type = V4L2_BUF_TYPE_VIDEO_CAPTURE, .memory = V4L2_MEMORY_MMAP};
    assert_ok(sys.ops->ioctl(e, fd, VIDIOC_REQBUFS, &rb));
    assert_int_equal(rb.count, 3); /* the driver insists on 3 */
    assert_int_equal(sys.ops->ioctl(e, fd, VIDIOC_S_FMT, &f), -1);
    assert_int_equal(errno, EBUSY);
    struct v4l2_control c = {.id = V4L2_CID_EXPOSURE_ABSOLUTE, .value = 0};
    assert_int_equal(sys.ops->ioctl(e, fd, VIDIOC_S_CTRL, &c), -1);
    assert_int_equal(errno, ERANGE);
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    for (int i = 0; i < 3; i++) {
        struct v4l2_buffer qb = {.index = (uint32_t)i, .type = type, .memory = V4L2_MEMORY_MMAP};
        assert_ok(sys.ops->ioctl(e, fd, VIDIOC_QUERYBUF, &qb));
        assert_true(sys.ops->mmap(e, NULL, qb.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd,
                                  (off_t)qb.m.offset) == MAP_FAILED); /* capture buffers are read-only */
        void *m = sys.ops->mmap(e, NULL, qb.length, PROT_READ, MAP_SHARED, fd, (off_t)qb.m.offset);
        assert_true(m == sim_v4l2emu_buffer(e, i));
        assert_ok(sys.ops->ioctl(e, fd, VIDIOC_QBUF, &qb));
    }
    struct pollfd pfd = {fd, POLLIN, 0};
    assert_int_equal(sys.ops->poll(e, &pfd, 1, 0), 0); /* not streaming */
    assert_ok(sys.ops->ioctl(e, fd, VIDIOC_STREAMON, &type));
    assert_int_equal(sys.ops->poll(e, &pfd, 1, 0), 1);
    uint32_t seq = 0;
    for (int i = 0; i < 5; i++) {
        struct v4l2_buffer qb = {.type = type, .memory = V4L2_MEMORY_MMAP};
        assert_ok(sys.ops->ioctl(e, fd, VIDIOC_DQBUF, &qb));
        assert_int_equal(qb.sequence, seq++);
        assert_int_equal(qb.bytesused, f.fmt.pix.sizeimage);
        assert_int_equal(qb.flags & V4L2_BUF_FLAG_TSTAMP_SRC_MASK, V4L2_BUF_FLAG_TSTAMP_SRC_SOE);
        const uint8_t *px = sim_v4l2emu_buffer(e, (int)qb.index);
        assert_int_equal(px[1], 128); /* YUYV: neutral chroma between the luma bytes */
        assert_ok(sys.ops->ioctl(e, fd, VIDIOC_QBUF, &qb));
    }
    e->cfg.fault[SIM_V4L2EMU_UNPLUG].at = (int)e->frames; /* unplug now */
    struct v4l2_buffer qb = {.type = type, .memory = V4L2_MEMORY_MMAP};
    assert_int_equal(sys.ops->ioctl(e, fd, VIDIOC_DQBUF, &qb), -1);
    assert_int_equal(errno, ENODEV);
    assert_int_equal(sys.ops->poll(e, &pfd, 1, 0), 1);
    assert_true(pfd.revents & POLLHUP);
    assert_int_equal(sys.ops->ioctl(e, fd, VIDIOC_QUERYCAP, &cap), -1);
    assert_int_equal(errno, ENODEV);
    for (int i = 0; i < 3; i++) {
        assert_ok(sys.ops->munmap(e, (void *)sim_v4l2emu_buffer(e, i), e->len));
    }
    assert_ok(sys.ops->close(e, fd));
    b->close(&dev);
}

/* A driver that drops every frame starves its caller: DQBUF fails with EAGAIN after
 * SIM_V4L2EMU_MAX_DROPS dropped frames (found by tests/fuzz/fuzz_v4l2: it looped for ever,
 * rendering frame after frame). The alarm makes a hang a failure. */
static void test_v4l2emu_dropping_every_frame_does_not_hang(void **state)
{
    hal_device dev;
    const hal_backend *b;
    char err[256];
    assert_ok(hal_device_open(spec_of("v4l2emu", "drop=%1"), &dev, &b, err, sizeof err));
    sim_v4l2emu *e = (sim_v4l2emu *)sim_v4l2emu_of(b, &dev);
    assert_non_null(e);
    hal_sys sys = sim_v4l2emu_sys(e);
    int fd = sys.ops->open(e, SIM_V4L2EMU_PATH, O_RDWR);
    assert_int_equal(fd, SIM_V4L2EMU_FD);
    struct v4l2_requestbuffers rb = {.count = 2, .type = V4L2_BUF_TYPE_VIDEO_CAPTURE, .memory = V4L2_MEMORY_MMAP};
    assert_ok(sys.ops->ioctl(e, fd, VIDIOC_REQBUFS, &rb));
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    struct v4l2_buffer qb = {.index = 0, .type = type, .memory = V4L2_MEMORY_MMAP};
    assert_ok(sys.ops->ioctl(e, fd, VIDIOC_QBUF, &qb));
    assert_ok(sys.ops->ioctl(e, fd, VIDIOC_STREAMON, &type));
    alarm(120);
    for (int call = 1; call <= 2; call++) {
        struct v4l2_buffer dq = {.type = type, .memory = V4L2_MEMORY_MMAP};
        assert_int_equal(sys.ops->ioctl(e, fd, VIDIOC_DQBUF, &dq), -1);
        assert_int_equal(errno, EAGAIN);
        assert_int_equal(e->fired[SIM_V4L2EMU_DROP], (unsigned long)(call * SIM_V4L2EMU_MAX_DROPS));
    }
    alarm(0);
    assert_ok(sys.ops->ioctl(e, fd, VIDIOC_STREAMOFF, &type));
    assert_ok(sys.ops->close(e, fd));
    b->close(&dev);
}

/* ---- zero copy --------------------------------------------------------------------------------- */

typedef struct checking_sink {
    fw_sink decoder;
    const sim_v4l2emu *emu;
    int fed, in_place;
} checking_sink;

static int cs_begin(void *ctx, const pde_pattern *p, int n)
{
    checking_sink *c = ctx;
    return c->decoder.begin(c->decoder.ctx, p, n);
}

static int cs_feed(void *ctx, const hal_frame *f, int k)
{
    checking_sink *c = ctx;
    c->fed++;
    for (int i = 0; i < c->emu->nbuf; i++) {
        if (f->data == sim_v4l2emu_buffer(c->emu, i)) {
            c->in_place++;
        }
    }
    return c->decoder.feed(c->decoder.ctx, f, k);
}

#include "fw/decode_sink.h"

static void test_v4l2_frames_reach_the_decoder_in_the_drivers_buffers(void **state)
{
    fw_hw h;
    fw_hw_init(&h);
    char err[512];
    assert_ok(fw_hw_open(&h, spec_of("v4l2emu", "fmt=Y10P"), err, sizeof err));
    const hal_capture *meta = h.dev.capture;
    hal_camera_format want = {meta->width, meta->height, HAL_PIX_Y10P, 10};
    assert_ok(h.dev.camera.ops->open(h.dev.camera.ctx, &want));
    fw_decode_sink ds;
    fw_decode_sink_init(&ds, meta->width, meta->height, 10, meta->rig.projector.width,
                        meta->rig.projector.height, NULL);
    checking_sink cs = {fw_decode_sink_ops(&ds), sim_v4l2emu_of(h.backend, &h.dev), 0, 0};
    fw_sink sink = {cs_begin, cs_feed, &cs, NULL};
    pde_pattern pats[32];
    int n;
    assert_ok(pde_pattern_standard_set(meta->rig.projector.width, pats, 32, &n));
    fw_session_stats st;
    assert_ok(fw_session_run(&h.dev.camera, &h.dev.projector, pats, n, NULL, &sink, &st, err, sizeof err));
    assert_int_equal(cs.fed, n);
    assert_int_equal(cs.in_place, n); /* every frame the decoder read was the driver's memory */
    assert_int_equal(ds.dec.next, n);
    fw_decode_sink_free(&ds);
    fw_hw_close(&h);
}

/* ---- the fault table ----------------------------------------------------------------------------- */

enum expect { SAME, WITHIN, REFUSED };

static void test_v4l2emu_fault_table(void **state)
{
    baseline();
    static const struct {
        const char *opts;
        int fault;           /* the knob that must have fired, -1 none */
        enum expect expect;
        const char *names;   /* REFUSED: the message names the fault */
    } table[] = {
        {"eintr=@2+%5", SIM_V4L2EMU_EINTR, SAME, NULL},
        {"eagain=%3", SIM_V4L2EMU_EAGAIN, SAME, NULL},
        {"drop=@5", SIM_V4L2EMU_DROP, WITHIN, NULL},
        {"buferr=@3", SIM_V4L2EMU_BUFERR, WITHIN, NULL},
        {"short=@4", SIM_V4L2EMU_SHORT, WITHIN, NULL},
        {"pollerr=@6", SIM_V4L2EMU_POLLERR, WITHIN, NULL},
        {"eio=@8", SIM_V4L2EMU_EIO, WITHIN, NULL},
        {"buferr=%4", SIM_V4L2EMU_BUFERR, WITHIN, NULL},
        {"buferr=%1", SIM_V4L2EMU_BUFERR, REFUSED, "flagged corrupt"},
        {"short=%1", SIM_V4L2EMU_SHORT, REFUSED, "flagged corrupt"},
        /* lost frames are retaken, 4 times a scan at most (fw/session.h) */
        {"drop=%6", SIM_V4L2EMU_DROP, WITHIN, NULL},
        {"drop=%3", SIM_V4L2EMU_DROP, REFUSED, "dropped), more than the 4 retakes a scan allows"},
        {"eio=%3", SIM_V4L2EMU_EIO, REFUSED, "with a device I/O error), more than"},
        {"pollerr=%3", SIM_V4L2EMU_POLLERR, REFUSED, "with a device I/O error), more than"},
        {"unplug=@9", SIM_V4L2EMU_UNPLUG, REFUSED, "no such device"},
        {"unplug=@0", SIM_V4L2EMU_UNPLUG, REFUSED, "no such device"},
    };
    print_message("  %-14s %-8s %s\n", "fault", "outcome", "detail");
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++) {
        run r = measure(spec_of("v4l2emu", table[i].opts), -1);
        if (table[i].fault >= 0 && r.fired[table[i].fault] == 0) {
            fail_msg("%s: the fault never fired", table[i].opts);
        }
        if (r.rc == 0) {
            print_message("  %-14s %-8s area %.3f mm2 (fault-free %.3f), %d retakes, %d retries, %d again\n",
                          table[i].opts, memcmp(&r.m, &g_emu.m, sizeof r.m) == 0 ? "same" : "within",
                          r.m.area_mm2, g_emu.m.area_mm2, r.retakes, r.retries, r.again);
        } else {
            print_message("  %-14s %-8s %s\n", table[i].opts, "refused", r.err);
        }
        switch (table[i].expect) {
        case SAME:
            assert_identical(&g_emu, &r, table[i].opts);
            break;
        case WITHIN:
            if (r.rc) {
                fail_msg("%s: refused (%s), expected figures", table[i].opts, r.err);
            }
            assert_within_targets(&r.m, &g_emu.m, table[i].opts);
            break;
        case REFUSED:
            if (r.rc == 0) {
                fail_msg("%s: gave figures (area %.3f), expected a refusal naming the fault", table[i].opts,
                         r.m.area_mm2);
            }
            if (strstr(r.err, table[i].names) == NULL) {
                fail_msg("%s: refused with \"%s\", which does not say \"%s\"", table[i].opts, r.err,
                         table[i].names);
            }
            break;
        }
        run_free(&r);
    }
}

/* ---- projector latency -------------------------------------------------------------------------- */

static void test_calibrate_latency_finds_0_to_3_frames_and_the_session_uses_it(void **state)
{
    baseline();
    for (int L = 0; L <= 3; L++) {
        char opt[32];
        snprintf(opt, sizeof opt, "latency=%d", L);
        const char *spec = spec_of("v4l2emu", opt);
        fw_hw h;
        fw_hw_init(&h);
        h.no_sync = true;
        char err[512];
        assert_ok(fw_hw_open(&h, spec, err, sizeof err));
        fw_latency lat;
        int rc = fw_latency_measure(&h.dev, 3, &lat, err, sizeof err);
        fw_hw_close(&h);
        if (rc) {
            fail_msg("latency=%d: %s", L, err);
        }
        print_message("  latency=%d: measured %lld us, %d frames of %lld us\n", L, (long long)lat.latency_us,
                      lat.frames, (long long)lat.frame_period_us);
        assert_int_equal(lat.frames, L);
        assert_int_equal(lat.min_us, lat.max_us);
        assert_near((double)lat.latency_us, L * 16667.0, 1.0);
        if (L != 0 && L != 2) {
            continue; /* the measurements below at 0 and 2 frames */
        }
        run r = measure(spec, (double)lat.latency_us);
        if (r.rc) {
            fail_msg("latency=%d with the measured %lld us: %s", L, (long long)lat.latency_us, r.err);
        }
        if (L == 0) {
            assert_identical(&g_emu, &r, "latency 0");
        } else {
            assert_within_targets(&r.m, &g_emu.m, spec);
        }
        run_free(&r);
        if (L > 0) {
            /* the device's latency unknown to the session: refused, not another number */
            run u = measure(spec, 0);
            if (u.rc == 0) {
                fail_msg("latency=%d with no latency given: figures (area %.3f) instead of a refusal", L,
                         u.m.area_mm2);
            }
            run_free(&u);
        }
    }
}

static int teardown_group(void **state)
{
    run_free(&g_sim);
    run_free(&g_emu);
    if (g_scene[0] != '\0') {
        unlink(g_scene);
        rmdir(g_dir);
    }
    return 0;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_v4l2emu_figures_are_identical_to_sim),
        cmocka_unit_test(test_v4l2emu_8_bit_grey_and_yuyv_luma_agree),
        cmocka_unit_test(test_v4l2emu_buffer_negotiation_changes_nothing),
        cmocka_unit_test(test_v4l2emu_ioctl_contract),
        cmocka_unit_test(test_v4l2emu_dropping_every_frame_does_not_hang),
        cmocka_unit_test(test_v4l2_frames_reach_the_decoder_in_the_drivers_buffers),
        cmocka_unit_test(test_v4l2emu_fault_table),
        cmocka_unit_test(test_calibrate_latency_finds_0_to_3_frames_and_the_session_uses_it),
    };
    return cmocka_run_group_tests(tests, setup_group, teardown_group);
}
