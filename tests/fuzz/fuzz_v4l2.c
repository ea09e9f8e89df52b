/* libFuzzer target: the HAL's V4L2 backend (hal/src/v4l2.c) driving the emulated V4L2
 * driver (host-sim's v4l2emu) over the simulator's camera, with the driver's answers
 * made hostile. An input is
 *   OPTIONS '\n'   the emulator's options, comma-separated, as a "v4l2emu:" device takes
 *                  them (fmt=Y10+GREY, grant=3, drop=@2+%5, ...: sim_v4l2emu_option)
 *   N, PROGRAM     N bytes: the sensor's bit depth, the format asked for, then the HAL
 *                  calls (open, set_exposure, start, dequeue, requeue, stop, close)
 *   ANSWERS        the rest: one byte a system call, read as the call is made: below
 *                  0x80 the emulator's honest answer; 0x80..0x9f the call fails with an
 *                  errno (not passed on); from 0xa0 the emulator answers and one field
 *                  of its answer (a format's size or fourcc, a granted count, a buffer's
 *                  index, offset, length, bytesused, sequence, flags or timestamp, a
 *                  control's range, poll's events, fstat's mode) is replaced by the next
 *                  four bytes. A mapping is never faked: mmap fails or maps what it
 *                  was asked, as the kernel guarantees.
 * Asserts: no crash, leak or hang; every refusal is one line, and a refusal that says
 * the device failed carries its reason; a lent frame lies in the buffer it names, its
 * every pixel can be read there (ASan checks), its flags are the HAL's; the counts of
 * lent buffers hold. */
#include "fuzzkit.h"
#include "hal/hal.h"
#include "hal/v4l2.h"
#include "sim/render.h"
#include "sim/scene.h"
#include "sim/simhal.h"
#include "sim/v4l2emu.h"

#include <errno.h>
#include <math.h>
#include <sys/mman.h>

#include <linux/videodev2.h>

/* ---- the input as streams of bytes ---------------------------------------------------------- */

static fk_stream g_ans; /* the driver's answers */
static size_t g_ans_total, g_ans_used;
static bool g_trace; /* FUZZ_TRACE set: each call's outcome on stderr */

/* ---- the hostile seam: the emulator's answers, some replaced ------------------------------- */

static sim_v4l2emu g_emu;
static sim_v4l2emu_config g_cfg; /* the options of the input */

static const int g_errnos[16] = {EINTR, EAGAIN, EIO,    ENODEV, EBUSY, EINVAL, ENOMEM, ENOTTY,
                                 ERANGE, EPERM, ENOENT, EFAULT, ENXIO, EPIPE,  ENOSPC, ETIMEDOUT};

/* One answer byte: 0 honest, 1 fail (errno set), 2 + k corrupt field k (*val) */
static int verdict(uint32_t *val)
{
    g_ans_used = g_ans_total - g_ans.n;
    uint8_t t = fk_take(&g_ans);
    if (t < 0x80) {
        return 0;
    }
    if (t < 0xa0) {
        errno = g_errnos[t & 15];
        return 1;
    }
    *val = (uint32_t)fk_take_le(&g_ans, 4);
    return 2 + (t - 0xa0);
}

static int h_open(void *ctx, const char *path, int flags)
{
    uint32_t v;
    int k = verdict(&v);
    return k == 1 ? -1 : sim_v4l2emu_sys_ops.open(ctx, path, flags);
}

static int h_close(void *ctx, int fd)
{
    uint32_t v;
    return verdict(&v) == 1 ? -1 : sim_v4l2emu_sys_ops.close(ctx, fd);
}

static int h_fstat(void *ctx, int fd, struct stat *st)
{
    uint32_t v;
    int k = verdict(&v);
    if (k == 1) {
        return -1;
    }
    int r = sim_v4l2emu_sys_ops.fstat(ctx, fd, st);
    if (r == 0 && k >= 2) {
        st->st_mode = (mode_t)v;
    }
    return r;
}

static void corrupt(unsigned long req, void *arg, int field, uint32_t v)
{
    switch (req) {
    case VIDIOC_QUERYCAP: {
        struct v4l2_capability *c = arg;
        if (field % 2) c->capabilities = v;
        else c->device_caps = v;
        break;
    }
    case VIDIOC_ENUM_FMT: {
        struct v4l2_fmtdesc *d = arg;
        d->pixelformat = v;
        break;
    }
    case VIDIOC_G_FMT:
    case VIDIOC_S_FMT:
    case VIDIOC_TRY_FMT: {
        struct v4l2_pix_format *p = &((struct v4l2_format *)arg)->fmt.pix;
        switch (field % 5) {
        case 0: p->width = v; break;
        case 1: p->height = v; break;
        case 2: p->pixelformat = v; break;
        case 3: p->bytesperline = v; break;
        default: p->sizeimage = v; break;
        }
        break;
    }
    case VIDIOC_QUERYCTRL: {
        struct v4l2_queryctrl *q = arg;
        switch (field % 4) {
        case 0: q->minimum = (int32_t)v; break;
        case 1: q->maximum = (int32_t)v; break;
        case 2: q->default_value = (int32_t)v; break;
        default: q->flags = v; break;
        }
        break;
    }
    case VIDIOC_REQBUFS: {
        struct v4l2_requestbuffers *r = arg;
        r->count = v;
        break;
    }
    case VIDIOC_QUERYBUF:
    case VIDIOC_DQBUF: {
        struct v4l2_buffer *b = arg;
        switch (field % 8) {
        case 0: b->index = v; break;
        case 1: b->length = v; break;
        case 2: b->m.offset = v; break;
        case 3: b->bytesused = v; break;
        case 4: b->sequence = v; break;
        case 5: b->flags = v; break;
        case 6: b->timestamp.tv_sec = (time_t)(((uint64_t)v << 32) | v); break;
        default: b->timestamp.tv_usec = (suseconds_t)(int32_t)v; break;
        }
        break;
    }
    default: /* no answer to change */
        break;
    }
}

static int h_ioctl(void *ctx, int fd, unsigned long req, void *arg)
{
    if (g_trace) {
        fprintf(stderr, "  ioctl %s takes answer byte %zu\n", req == VIDIOC_DQBUF ? "DQBUF" : "", g_ans_used);
    }
    uint32_t v = 0;
    int k = verdict(&v);
    if (k == 1) {
        return -1;
    }
    int r = sim_v4l2emu_sys_ops.ioctl(ctx, fd, req, arg);
    if (r == 0 && k >= 2) {
        corrupt(req, arg, k - 2, v);
    }
    return r;
}

static void *h_mmap(void *ctx, void *addr, size_t length, int prot, int flags, int fd, off_t offset)
{
    uint32_t v;
    if (verdict(&v) == 1) {
        return MAP_FAILED;
    }
    return sim_v4l2emu_sys_ops.mmap(ctx, addr, length, prot, flags, fd, offset);
}

static int h_munmap(void *ctx, void *addr, size_t length)
{
    uint32_t v;
    if (verdict(&v) == 1) {
        return -1;
    }
    return sim_v4l2emu_sys_ops.munmap(ctx, addr, length);
}

static int h_poll(void *ctx, struct pollfd *fds, nfds_t nfds, int timeout_ms)
{
    uint32_t v = 0;
    int k = verdict(&v);
    if (k == 1) {
        return (v & 1) ? 0 : -1; /* a timeout, or a failure with errno */
    }
    int r = sim_v4l2emu_sys_ops.poll(ctx, fds, nfds, timeout_ms);
    if (k >= 2 && nfds > 0) {
        fds[0].revents = (short)(v & 0x3f);
        r = fds[0].revents != 0;
    }
    return r;
}

static ssize_t h_read(void *ctx, int fd, void *buf, size_t count)
{
    return sim_v4l2emu_sys_ops.read(ctx, fd, buf, count);
}

static const hal_sys_ops g_hostile = {h_open, h_close, h_fstat, h_ioctl, h_mmap, h_munmap, h_poll, h_read};

/* ---- the simulated sensors: bowl-plane at a twentieth of the camera's size ------------------- */

static const int g_bits[3] = {10, 12, 16};
static sim_scene g_scene[3];
static sim_device g_dev[3];

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    char err[512] = "";
    g_trace = getenv("FUZZ_TRACE") != NULL;
    for (int i = 0; i < 3; i++) {
        sim_scene *sc = &g_scene[i];
        fk_check(sim_scene_builtin("bowl-plane", sc) == 0, "no bowl-plane scene");
        sim_scene_scale_camera(sc, 0.05);
        sc->sensor.bit_depth = g_bits[i];
        if (sc->sensor.black_level >= (1 << g_bits[i])) {
            sc->sensor.black_level = 0;
        }
        fk_check(sim_scene_prepare(sc, err, sizeof err) == 0, "scene: %s", err);
        sim_optics o;
        sim_optics_level(1, &o);
        fk_check(sim_device_init(&g_dev[i], sc, &o, 1, err, sizeof err) == 0, "sim device: %s", err);
    }
    return 0;
}

/* ---- the HAL's calls --------------------------------------------------------------------------- */

static hal_v4l2 g_v;
static hal_frame g_lent[HAL_V4L2_MAX_BUFFERS];
static int g_nlent;

/* a refusal: one line; the device's failures and refused set-ups name their reason */
static void refusal(const char *call, int rc)
{
    fk_check(strchr(g_v.err, '\n') == NULL, "%s (%d): a reason of more than one line: \"%s\"", call, rc,
             g_v.err);
    bool silent = rc == HAL_EAGAIN || rc == HAL_EINTR || rc == HAL_ETIMEDOUT || rc == HAL_ESTATE ||
                  rc == HAL_EINVAL;
    fk_check(silent || g_v.err[0] != '\0', "%s refused (%s) without a reason", call, hal_strerror(rc));
    fk_check(rc == HAL_EIO || rc == HAL_EAGAIN || rc == HAL_EINTR || rc == HAL_ENOMEM || rc == HAL_EBUSY ||
             rc == HAL_ENODEV || rc == HAL_EINVAL || rc == HAL_ETIMEDOUT || rc == HAL_ESTATE,
             "%s gave %d, not a HAL status", call, rc);
}

static void invariants(void)
{
    int lent = 0;
    for (int i = 0; i < HAL_V4L2_MAX_BUFFERS; i++) {
        lent += g_v.buf[i].lent;
        fk_check(!g_v.buf[i].lent || i < g_v.nbuffers, "buffer %d lent but not granted", i);
    }
    fk_check(g_v.lent == lent && lent == g_nlent, "%d buffers lent, the backend counts %d, the caller %d",
             lent, g_v.lent, g_nlent);
    fk_check(g_v.nbuffers >= 0 && g_v.nbuffers <= HAL_V4L2_MAX_BUFFERS, "%d buffers", g_v.nbuffers);
    fk_check(!g_v.streaming || (g_v.fd >= 0 && g_v.lent <= g_v.lend_limit && g_v.lend_limit <= g_v.nbuffers),
             "streaming with fd %d, %d lent of %d (%d buffers)", g_v.fd, g_v.lent, g_v.lend_limit,
             g_v.nbuffers);
}

static uint64_t g_sum;

/* a lent frame: inside its buffer, every pixel readable */
static void look_at(const hal_frame *f)
{
    fk_check(f->buffer_index >= 0 && f->buffer_index < g_v.nbuffers, "frame in buffer %d", f->buffer_index);
    const hal_v4l2_buffer *b = &g_v.buf[f->buffer_index];
    fk_check(f->data == b->start && f->size <= b->length, "a frame outside its buffer");
    fk_check(f->width >= 1 && f->height >= 1 && f->stride >= 1, "a frame of %dx%d, stride %d", f->width,
             f->height, f->stride);
    size_t row = hal_row_bytes(f->format, f->width);
    fk_check(row > 0 && (size_t)f->stride >= row &&
             (size_t)f->stride * (size_t)(f->height - 1) + row <= b->length,
             "a %dx%d frame (stride %d) does not fit its %zu-byte buffer", f->width, f->height, f->stride,
             b->length);
    fk_check((f->flags & ~(HAL_FRAME_ERR_CORRUPT | HAL_FRAME_ERR_DROPPED)) == 0, "frame flags %#x", f->flags);
    for (int y = 0; y < f->height; y++) {
        for (int x = 0; x < f->width; x++) {
            g_sum += hal_frame_pixel(f, x, y);
        }
    }
}

static void forget_lent(void)
{
    g_nlent = 0;
}

static void do_dequeue(int timeout)
{
    hal_frame f;
    g_v.err[0] = '\0';
    int rc = hal_v4l2_ops.dequeue(&g_v, &f, timeout);
    if (rc == 0) {
        look_at(&f);
        fk_check(g_nlent < HAL_V4L2_MAX_BUFFERS, "more frames lent than buffers");
        g_lent[g_nlent++] = f;
    } else {
        refusal("dequeue", rc);
    }
}

static void do_requeue(uint8_t which)
{
    if (g_nlent == 0 || which >= 0xf0) {
        /* a frame the backend never lent */
        hal_frame f;
        memset(&f, 0, sizeof f);
        f.buffer_index = (int)(which & 0x3f) - 8;
        int rc = hal_v4l2_ops.requeue(&g_v, &f);
        fk_check(rc != 0 || (f.buffer_index >= 0 && f.buffer_index < g_v.nbuffers),
                 "a frame of buffer %d requeued", f.buffer_index);
        return;
    }
    int k = which % g_nlent;
    g_v.err[0] = '\0';
    int rc = hal_v4l2_ops.requeue(&g_v, &g_lent[k]);
    if (rc == 0) {
        g_lent[k] = g_lent[--g_nlent];
    } else {
        refusal("requeue", rc);
    }
}

static const float g_gains[8] = {1.0f, 0.5f, 2.0f, 0.0f, -1.0f, 64.0f, 1e-3f, 1.0625f};

static void run(fk_stream *prog)
{
    int sensor = fk_take(prog) % 3;
    static const hal_pixfmt fmts[6] = {HAL_PIX_Y8, HAL_PIX_Y16, HAL_PIX_Y10P, HAL_PIX_Y12P, HAL_PIX_YUYV,
                                       (hal_pixfmt)0};
    hal_camera_format want0;
    want0.format = fmts[fk_take(prog) % 6];
    want0.bit_depth = fk_take(prog) % 20;
    want0.width = fk_take(prog);
    want0.width |= fk_take(prog) << 8;
    want0.height = fk_take(prog);
    want0.height |= fk_take(prog) << 8;
    sim_v4l2emu_init(&g_emu, sim_device_camera(&g_dev[sensor]), g_scene[sensor].rig.camera.width,
                     g_scene[sensor].rig.camera.height, g_bits[sensor], &g_cfg);
    hal_v4l2_init(&g_v, SIM_V4L2EMU_PATH);
    g_v.sys.ops = &g_hostile;
    g_v.sys.ctx = &g_emu;
    forget_lent();
    for (int n = 0; n < 96 && prog->n > 0; n++) {
        uint8_t op = fk_take(prog);
        int rc = 0;
        g_v.err[0] = '\0';
        switch (op % 8) {
        case 0: {
            hal_camera_format want = want0;
            rc = hal_v4l2_ops.open(&g_v, &want);
            if (rc == 0) {
                fk_check(want.width == g_v.width && want.height == g_v.height && want.format == g_v.format &&
                         want.bit_depth == g_v.bit_depth && g_v.fd >= 0, "open granted another format");
                fk_check(g_v.image_bytes >= hal_row_bytes(g_v.format, g_v.width), "image of %zu bytes",
                         g_v.image_bytes);
            } else {
                refusal("open", rc);
            }
            break;
        }
        case 1: {
            uint32_t us = (uint32_t)fk_take(prog) * 97u;
            us += (uint32_t)fk_take(prog) * 25000u;
            float gain = g_gains[fk_take(prog) % 8];
            if (op & 0x80) {
                gain = (op & 0x40) ? NAN : INFINITY;
            }
            rc = hal_v4l2_ops.set_exposure(&g_v, us, gain);
            if (rc != 0) {
                refusal("set_exposure", rc);
            }
            break;
        }
        case 2:
            rc = hal_v4l2_ops.start(&g_v, fk_take(prog) % 40);
            if (rc != 0) {
                refusal("start", rc);
            }
            break;
        case 3:
            do_dequeue((op >> 3) % 3 == 2 ? -1 : (op >> 3) % 3 * 10);
            break;
        case 4:
            do_requeue(fk_take(prog));
            break;
        case 5:
            rc = hal_v4l2_ops.stop(&g_v);
            forget_lent();
            if (rc != 0) {
                refusal("stop", rc);
            }
            break;
        case 6:
            hal_v4l2_ops.close(&g_v);
            forget_lent();
            fk_check(g_v.fd < 0 && !g_v.streaming, "closed but fd %d", g_v.fd);
            break;
        default: /* a capture loop's steps: dequeue, requeue */
            for (int i = 0; i <= (op >> 3) % 8; i++) {
                do_dequeue(0);
                if (g_nlent > 0) {
                    do_requeue(0);
                }
            }
            break;
        }
        invariants();
        if (g_trace) {
            fprintf(stderr, "op %d (%u): rc %d, %d lent, frames %lu, err \"%s\"\n", op % 8, op, rc, g_nlent,
                    g_emu.frames, g_v.err);
        }
    }
    hal_v4l2_ops.close(&g_v);
    forget_lent();
    sim_v4l2emu_free(&g_emu);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const uint8_t *nl = memchr(data, '\n', size < 256 ? size : 256);
    if (nl == NULL) {
        return 0;
    }
    char opts[256];
    size_t olen = (size_t)(nl - data);
    memcpy(opts, data, olen);
    opts[olen] = '\0';
    sim_v4l2emu_config_none(&g_cfg);
    char *save = NULL;
    for (char *tok = strtok_r(opts, ",", &save); tok != NULL; tok = strtok_r(NULL, ",", &save)) {
        char err[512] = "";
        int r = sim_v4l2emu_option(&g_cfg, tok, err, sizeof err);
        fk_check(r >= -1 && r <= 1, "sim_v4l2emu_option gave %d", r);
        if (r < 0) {
            fk_check(err[0] != '\0' && strchr(err, '\n') == NULL, "an option refused without a one-line reason");
            return 0;
        }
    }
    fk_stream in = {nl + 1, size - olen - 1};
    size_t plen = fk_take(&in);
    if (plen > in.n) {
        plen = in.n;
    }
    fk_stream prog = {in.p, plen};
    g_ans.p = in.p + plen;
    g_ans.n = in.n - plen;
    g_ans_total = g_ans.n;
    run(&prog);
    return 0;
}
