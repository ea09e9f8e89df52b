/* The V4L2 backend without hardware: format mapping and exposure units, the errors of
 * missing and non-V4L2 devices, and streaming against an emulated driver. The emulation
 * stands behind the backend's system-call seam (hal/sys.h) for one device path and
 * descriptor, and behaves as the V4L2 API documents a
 * single-planar mmap capture device: its own format list and default, REQBUFS granting a
 * minimum count, a FIFO of queued buffers, sequence numbers, V4L2_BUF_FLAG_ERROR,
 * end-of-frame timestamps. Every other descriptor goes to the kernel. */
#include "testkit.h"
#include "hal/v4l2.h"
#include "hal/sys.h"
#include "hal/capture.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <linux/videodev2.h>

#ifndef V4L2_PIX_FMT_Y12P
#define V4L2_PIX_FMT_Y12P v4l2_fourcc('Y', '1', '2', 'P')
#endif

/* ---- the emulated driver ------------------------------------------------------------------ */

#define FK_W 64
#define FK_H 40
#define FK_MAXBUF 8
#define FK_OFFSET_STEP 0x10000u

static struct fake {
    bool on;
    bool opened;
    uint32_t list[4];
    int nlist;                 /* formats offered; list[0] is the driver's default */
    uint32_t fourcc, bpl, sizeimage;
    int nbuf, grant_min;
    uint8_t *mem[FK_MAXBUF];
    size_t len;
    int fifo[FK_MAXBUF], nq;
    bool streaming, stall;
    uint32_t seq;
    uint32_t skip_next;
    bool error_next, short_next;
    int32_t exposure, exposure_auto, gain;
    int mmaps, munmaps;
    bool bad_time_next;        /* the next buffer's timestamp is no time */
} fk;

#define FK_FD 1000          /* the descriptor the emulated driver hands out */
#define FK_PATH "/dev/video-emulated"

static bool is_fake(int fd)
{
    return fk.on && fd == FK_FD;
}

static void fake_reset(void)
{
    for (int i = 0; i < FK_MAXBUF; i++) free(fk.mem[i]);
    memset(&fk, 0, sizeof fk);
    fk.on = true;
    fk.list[0] = V4L2_PIX_FMT_GREY;
    fk.list[1] = V4L2_PIX_FMT_Y10P;
    fk.list[2] = V4L2_PIX_FMT_Y10;
    fk.nlist = 3;
    fk.grant_min = 1;
    fk.exposure_auto = V4L2_EXPOSURE_APERTURE_PRIORITY;
}

static uint16_t fake_pixel(uint32_t seq, int i, int j, int bits)
{
    return (uint16_t)((uint32_t)(i * 7 + j * 13) + seq * 3u) & (uint16_t)((1u << bits) - 1u);
}

static void fake_fill(uint8_t *mem, uint32_t seq)
{
    hal_pixfmt f;
    int bits;
    hal_v4l2_format_from_fourcc(fk.fourcc, &f, &bits);
    uint16_t row[FK_W];
    for (int j = 0; j < FK_H; j++) {
        for (int i = 0; i < FK_W; i++) row[i] = fake_pixel(seq, i, j, bits);
        hal_pack_row(f, row, FK_W, mem + (size_t)j * fk.bpl);
    }
}

static int fake_ioctl(unsigned long req, void *arg)
{
    switch (req) {
    case VIDIOC_QUERYCAP: {
        struct v4l2_capability *c = arg;
        memset(c, 0, sizeof *c);
        memcpy(c->driver, "fake", 5);
        c->device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
        c->capabilities = c->device_caps | V4L2_CAP_DEVICE_CAPS;
        return 0;
    }
    case VIDIOC_ENUM_FMT: {
        struct v4l2_fmtdesc *d = arg;
        if (d->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || d->index >= (uint32_t)fk.nlist) return -EINVAL;
        d->pixelformat = fk.list[d->index];
        return 0;
    }
    case VIDIOC_S_FMT: {
        struct v4l2_format *f = arg;
        if (fk.nbuf > 0) return -EBUSY;
        uint32_t pick = fk.list[0];
        for (int i = 0; i < fk.nlist; i++) {
            if (fk.list[i] == f->fmt.pix.pixelformat) pick = fk.list[i];
        }
        hal_pixfmt hf = HAL_PIX_Y16; /* the row size of a format the HAL does not read */
        (void)hal_v4l2_format_from_fourcc(pick, &hf, NULL);
        fk.fourcc = pick;
        fk.bpl = (uint32_t)hal_row_bytes(hf, FK_W) + 8u; /* padded rows */
        fk.sizeimage = fk.bpl * FK_H;
        f->fmt.pix.pixelformat = pick;
        f->fmt.pix.width = FK_W;
        f->fmt.pix.height = FK_H;
        f->fmt.pix.bytesperline = fk.bpl;
        f->fmt.pix.sizeimage = fk.sizeimage;
        f->fmt.pix.field = V4L2_FIELD_NONE;
        return 0;
    }
    case VIDIOC_QUERYCTRL: {
        struct v4l2_queryctrl *q = arg;
        if (q->id == V4L2_CID_EXPOSURE_ABSOLUTE) {
            q->minimum = 1, q->maximum = 10000, q->default_value = 100;
        } else if (q->id == V4L2_CID_EXPOSURE_AUTO) {
            q->minimum = 0, q->maximum = 3, q->default_value = 3;
        } else if (q->id == V4L2_CID_ANALOGUE_GAIN) {
            q->minimum = 16, q->maximum = 255, q->default_value = 16;
        } else {
            return -EINVAL;
        }
        q->flags = 0;
        return 0;
    }
    case VIDIOC_S_CTRL: {
        struct v4l2_control *c = arg;
        if (c->id == V4L2_CID_EXPOSURE_ABSOLUTE) {
            if (c->value < 1 || c->value > 10000) return -ERANGE;
            fk.exposure = c->value;
        } else if (c->id == V4L2_CID_EXPOSURE_AUTO) {
            fk.exposure_auto = c->value;
        } else if (c->id == V4L2_CID_ANALOGUE_GAIN) {
            if (c->value < 16 || c->value > 255) return -ERANGE;
            fk.gain = c->value;
        } else {
            return -EINVAL;
        }
        return 0;
    }
    case VIDIOC_REQBUFS: {
        struct v4l2_requestbuffers *r = arg;
        if (r->memory != V4L2_MEMORY_MMAP) return -EINVAL;
        if (fk.streaming) return -EBUSY;
        for (int i = 0; i < FK_MAXBUF; i++) {
            free(fk.mem[i]);
            fk.mem[i] = NULL;
        }
        fk.nbuf = 0;
        fk.nq = 0;
        if (r->count == 0) return 0;
        int n = (int)r->count < fk.grant_min ? fk.grant_min : (int)r->count;
        if (n > FK_MAXBUF) n = FK_MAXBUF;
        fk.len = fk.sizeimage;
        for (int i = 0; i < n; i++) fk.mem[i] = calloc(1, fk.len);
        fk.nbuf = n;
        r->count = (uint32_t)n;
        return 0;
    }
    case VIDIOC_QUERYBUF: {
        struct v4l2_buffer *b = arg;
        if (b->index >= (uint32_t)fk.nbuf) return -EINVAL;
        b->length = (uint32_t)fk.len;
        b->m.offset = b->index * FK_OFFSET_STEP;
        return 0;
    }
    case VIDIOC_QBUF: {
        struct v4l2_buffer *b = arg;
        if (b->index >= (uint32_t)fk.nbuf) return -EINVAL;
        for (int i = 0; i < fk.nq; i++) {
            if (fk.fifo[i] == (int)b->index) return -EINVAL;
        }
        fk.fifo[fk.nq++] = (int)b->index;
        return 0;
    }
    case VIDIOC_DQBUF: {
        struct v4l2_buffer *b = arg;
        if (!fk.streaming) return -EINVAL;
        if (fk.nq == 0 || fk.stall) return -EAGAIN;
        int idx = fk.fifo[0];
        memmove(fk.fifo, fk.fifo + 1, (size_t)(fk.nq - 1) * sizeof fk.fifo[0]);
        fk.nq--;
        fk.seq += fk.skip_next;
        fk.skip_next = 0;
        fake_fill(fk.mem[idx], fk.seq);
        b->index = (uint32_t)idx;
        b->bytesused = fk.short_next ? fk.sizeimage / 2 : fk.sizeimage;
        b->flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_EOF |
                   (fk.error_next ? V4L2_BUF_FLAG_ERROR : 0u);
        b->sequence = fk.seq;
        b->timestamp.tv_sec = 100;
        b->timestamp.tv_usec = (long)(fk.seq * 1000u);
        if (fk.bad_time_next) {
            b->timestamp.tv_sec = (time_t)0x7fffffff7fffffffll;
        }
        fk.bad_time_next = false;
        fk.seq++;
        fk.error_next = fk.short_next = false;
        return 0;
    }
    case VIDIOC_STREAMON:
        if (fk.nbuf == 0) return -EINVAL;
        fk.streaming = true;
        return 0;
    case VIDIOC_STREAMOFF:
        fk.streaming = false;
        fk.nq = 0;
        return 0;
    default:
        return -ENOTTY;
    }
}

/* The seam (hal/sys.h): the emulated driver answers for FK_FD, the kernel for the rest. */
static int sys_open(void *ctx, const char *path, int flags)
{
    if (fk.on && strcmp(path, FK_PATH) == 0) {
        if (fk.opened) {
            errno = EBUSY;
            return -1;
        }
        fk.opened = true;
        return FK_FD;
    }
    return hal_sys_kernel_ops.open(NULL, path, flags);
}

static int sys_close(void *ctx, int fd)
{
    if (is_fake(fd)) {
        fk.opened = false;
        return 0;
    }
    return hal_sys_kernel_ops.close(NULL, fd);
}

static int sys_fstat(void *ctx, int fd, struct stat *st)
{
    if (is_fake(fd)) {
        memset(st, 0, sizeof *st);
        st->st_mode = S_IFCHR | 0660;
        st->st_rdev = makedev(81, 0);
        return 0;
    }
    return hal_sys_kernel_ops.fstat(NULL, fd, st);
}

static int sys_ioctl(void *ctx, int fd, unsigned long req, void *arg)
{
    if (!is_fake(fd)) {
        return hal_sys_kernel_ops.ioctl(NULL, fd, req, arg);
    }
    int r = fake_ioctl(req, arg);
    if (r < 0) {
        errno = -r;
        return -1;
    }
    return 0;
}

static void *sys_mmap(void *ctx, void *addr, size_t len, int prot, int flags, int fd, off_t off)
{
    if (!is_fake(fd)) {
        return hal_sys_kernel_ops.mmap(NULL, addr, len, prot, flags, fd, off);
    }
    size_t idx = (size_t)off / FK_OFFSET_STEP;
    if (idx >= (size_t)fk.nbuf || len != fk.len || (prot & PROT_WRITE)) {
        errno = EINVAL;
        return MAP_FAILED;
    }
    fk.mmaps++;
    return fk.mem[idx];
}

static int sys_munmap(void *ctx, void *addr, size_t len)
{
    for (int i = 0; i < fk.nbuf; i++) {
        if (fk.on && addr == fk.mem[i]) {
            fk.munmaps++;
            return 0;
        }
    }
    return hal_sys_kernel_ops.munmap(NULL, addr, len);
}

static int sys_poll(void *ctx, struct pollfd *fds, nfds_t n, int timeout)
{
    if (n == 1 && is_fake(fds[0].fd)) {
        fds[0].revents = (short)((fk.streaming && fk.nq > 0 && !fk.stall) ? POLLIN : 0);
        return fds[0].revents ? 1 : 0;
    }
    return hal_sys_kernel_ops.poll(NULL, fds, n, timeout);
}

static const hal_sys_ops fake_sys_ops = {sys_open, sys_close, sys_fstat, sys_ioctl,
                                         sys_mmap, sys_munmap, sys_poll, NULL};

/* hal_v4l2_init with the emulated driver on the seam */
static void init_on_seam(hal_v4l2 *v, const char *device)
{
    hal_v4l2_init(v, device);
    v->sys.ops = &fake_sys_ops;
    v->sys.ctx = NULL;
}

/* ---- tests ------------------------------------------------------------------------------------- */

static int teardown(void **state)
{
    fake_reset();
    fk.on = false;
    return 0;
}

static void test_v4l2_fourccs_map_to_hal_formats_and_back(void **state)
{
    struct { uint32_t fourcc; hal_pixfmt f; int bits; } m[] = {
        {V4L2_PIX_FMT_GREY, HAL_PIX_Y8, 8},    {V4L2_PIX_FMT_Y10, HAL_PIX_Y16, 10},
        {V4L2_PIX_FMT_Y12, HAL_PIX_Y16, 12},   {V4L2_PIX_FMT_Y16, HAL_PIX_Y16, 16},
        {V4L2_PIX_FMT_Y10P, HAL_PIX_Y10P, 10}, {v4l2_fourcc('Y', '1', '2', 'P'), HAL_PIX_Y12P, 12},
        {V4L2_PIX_FMT_YUYV, HAL_PIX_YUYV, 8},
    };
    for (size_t i = 0; i < sizeof m / sizeof m[0]; i++) {
        hal_pixfmt f = 0;
        int bits = 0;
        assert_ok(hal_v4l2_format_from_fourcc(m[i].fourcc, &f, &bits));
        assert_int_equal(f, m[i].f);
        assert_int_equal(bits, m[i].bits);
        assert_int_equal(hal_v4l2_fourcc(m[i].f, m[i].bits), m[i].fourcc);
    }
    assert_int_equal(hal_v4l2_format_from_fourcc(V4L2_PIX_FMT_RGB24, NULL, NULL), HAL_EINVAL);
    assert_int_equal(hal_v4l2_format_from_fourcc(V4L2_PIX_FMT_SRGGB10P, NULL, NULL), HAL_EINVAL);
    assert_int_equal(hal_v4l2_fourcc(HAL_PIX_Y16, 14), V4L2_PIX_FMT_Y16);
    assert_int_equal(hal_v4l2_fourcc((hal_pixfmt)0, 8), 0u);
}

static void test_v4l2_exposure_is_in_100_us_units_rounded(void **state)
{
    assert_int_equal(hal_v4l2_exposure_units(4000), 40);
    assert_int_equal(hal_v4l2_exposure_units(16667), 167);
    assert_int_equal(hal_v4l2_exposure_units(149), 1);
    assert_int_equal(hal_v4l2_exposure_units(150), 2);
    assert_int_equal(hal_v4l2_exposure_units(0), 1);
    assert_int_equal(hal_v4l2_exposure_units(UINT32_MAX), (int32_t)(UINT32_MAX / 100u));
}

static void test_v4l2_missing_or_non_v4l2_devices_give_enodev(void **state)
{
    fk.on = false;
    hal_v4l2 v;
    hal_camera_format want = {1280, 800, HAL_PIX_Y10P, 10};
    init_on_seam(&v, "/nonexistent/video7");
    assert_int_equal(hal_v4l2_ops.open(&v, &want), HAL_ENODEV);
    assert_non_null(strstr(v.err, "/nonexistent/video7"));
    init_on_seam(&v, "/dev/null"); /* a device, but it knows no VIDIOC_QUERYCAP */
    assert_int_equal(hal_v4l2_ops.open(&v, &want), HAL_ENODEV);
    assert_non_null(strstr(v.err, "not a V4L2 device"));
    char path[] = "/tmp/wsv4l2-XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    close(fd);
    init_on_seam(&v, path); /* a regular file */
    assert_int_equal(hal_v4l2_ops.open(&v, &want), HAL_ENODEV);
    unlink(path);
    assert_int_equal(v.fd, -1);
    hal_frame f;
    assert_int_equal(hal_v4l2_ops.set_exposure(&v, 4000, 1.0f), HAL_ESTATE);
    assert_int_equal(hal_v4l2_ops.start(&v, 4), HAL_ESTATE);
    assert_int_equal(hal_v4l2_ops.dequeue(&v, &f, 10), HAL_ESTATE);
    assert_int_equal(hal_v4l2_ops.requeue(&v, &f), HAL_ESTATE);
    assert_int_equal(hal_v4l2_ops.stop(&v), HAL_ESTATE);
    hal_v4l2_ops.close(&v);
}

static hal_v4l2 *open_fake(hal_camera_format *want)
{
    static hal_v4l2 v;
    init_on_seam(&v, FK_PATH);
    int rc = hal_v4l2_ops.open(&v, want);
    if (rc) fail_msg("open of the emulated device: %d %s", rc, v.err);
    return &v;
}

static void test_v4l2_lends_driver_buffers_in_place(void **state)
{
    fake_reset();
    hal_camera_format want = {1280, 800, HAL_PIX_Y10P, 10};
    hal_v4l2 *v = open_fake(&want);
    assert_int_equal(want.format, HAL_PIX_Y10P);
    assert_int_equal(want.width, FK_W);
    assert_int_equal(want.height, FK_H);
    assert_int_equal(fk.fourcc, V4L2_PIX_FMT_Y10P);
    assert_ok(hal_v4l2_ops.set_exposure(v, 4000, 1.0f));
    assert_ok(hal_v4l2_ops.start(v, 3));
    assert_int_equal(fk.nbuf, 3);
    assert_int_equal(fk.mmaps, 3);
    assert_true(fk.streaming);
    for (uint32_t k = 0; k < 10; k++) {
        hal_frame f;
        int rc = hal_v4l2_ops.dequeue(v, &f, 100);
        if (rc) fail_msg("dequeue %u: %d %s", k, rc, v->err);
        assert_true(f.data == fk.mem[f.buffer_index]); /* the driver's memory, not a copy */
        assert_int_equal(f.stride, (int)fk.bpl);
        assert_int_equal(f.size, fk.sizeimage);
        assert_int_equal(f.format, HAL_PIX_Y10P);
        assert_int_equal(f.bit_depth, 10);
        assert_int_equal(f.sequence, k);
        assert_int_equal(f.flags, 0u);
        assert_int_equal(f.pattern_index, HAL_PATTERN_UNKNOWN);
        /* end-of-frame time minus the exposure: the start of exposure */
        assert_int_equal(f.timestamp_us, 100000000 + (int64_t)k * 1000 - 4000);
        for (int j = 0; j < FK_H; j += 7) {
            for (int i = 0; i < FK_W; i++) {
                assert_int_equal(hal_frame_pixel(&f, i, j), fake_pixel(k, i, j, 10));
            }
        }
        assert_ok(hal_v4l2_ops.requeue(v, &f));
    }
    assert_ok(hal_v4l2_ops.stop(v));
    assert_int_equal(fk.munmaps, 3);
    assert_int_equal(fk.nbuf, 0); /* REQBUFS 0 released them */
    assert_false(fk.streaming);
    hal_v4l2_ops.close(v);
    assert_int_equal(v->fd, -1);
}

static void test_v4l2_flags_corrupt_and_dropped_frames(void **state)
{
    fake_reset();
    hal_camera_format want = {0, 0, HAL_PIX_Y8, 8};
    hal_v4l2 *v = open_fake(&want);
    assert_ok(hal_v4l2_ops.start(v, 2));
    hal_frame f;
    assert_ok(hal_v4l2_ops.dequeue(v, &f, 10));
    assert_int_equal(f.flags, 0u);
    assert_ok(hal_v4l2_ops.requeue(v, &f));
    fk.error_next = true;
    assert_ok(hal_v4l2_ops.dequeue(v, &f, 10));
    assert_int_equal(f.flags, HAL_FRAME_ERR_CORRUPT);
    assert_ok(hal_v4l2_ops.requeue(v, &f));
    fk.skip_next = 2;
    assert_ok(hal_v4l2_ops.dequeue(v, &f, 10));
    assert_int_equal(f.flags, HAL_FRAME_ERR_DROPPED);
    assert_int_equal(f.sequence, 4u);
    assert_ok(hal_v4l2_ops.requeue(v, &f));
    fk.short_next = true;
    assert_ok(hal_v4l2_ops.dequeue(v, &f, 10));
    assert_int_equal(f.flags, HAL_FRAME_ERR_CORRUPT);
    assert_int_equal(f.size, fk.sizeimage / 2);
    assert_ok(hal_v4l2_ops.requeue(v, &f));
    assert_ok(hal_v4l2_ops.dequeue(v, &f, 10));
    assert_int_equal(f.flags, 0u);
    hal_v4l2_ops.close(v); /* stops streaming too */
    assert_false(fk.streaming);
}

/* A driver's timestamp that is no time (found by tests/fuzz/fuzz_v4l2: its seconds times
 * a million overflowed int64) counts as none: the dequeue's time less the exposure. */
static void test_v4l2_a_timestamp_out_of_range_is_no_time(void **state)
{
    fake_reset();
    hal_camera_format want = {0, 0, HAL_PIX_Y8, 8};
    hal_v4l2 *v = open_fake(&want);
    assert_ok(hal_v4l2_ops.set_exposure(v, 4000, 1.0f));
    assert_ok(hal_v4l2_ops.start(v, 2));
    struct timespec t0, t1;
    hal_frame f;
    fk.bad_time_next = true;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    assert_ok(hal_v4l2_ops.dequeue(v, &f, 10));
    clock_gettime(CLOCK_MONOTONIC, &t1);
    int64_t lo = (int64_t)t0.tv_sec * 1000000 + t0.tv_nsec / 1000 - 4000;
    int64_t hi = (int64_t)t1.tv_sec * 1000000 + t1.tv_nsec / 1000 - 4000;
    assert_true(f.timestamp_us >= lo && f.timestamp_us <= hi);
    assert_ok(hal_v4l2_ops.requeue(v, &f));
    assert_ok(hal_v4l2_ops.dequeue(v, &f, 10)); /* the next is the driver's own again */
    assert_int_equal(f.timestamp_us, 100000000 + (int64_t)f.sequence * 1000 - 4000);
    hal_v4l2_ops.close(v);
}

static void test_v4l2_lends_at_most_n_buffers_and_times_out(void **state)
{
    fake_reset();
    fk.grant_min = 4; /* the driver insists on 4 buffers */
    hal_camera_format want = {0, 0, HAL_PIX_Y16, 10};
    hal_v4l2 *v = open_fake(&want);
    assert_int_equal(want.format, HAL_PIX_Y16);
    assert_int_equal(want.bit_depth, 10);
    assert_ok(hal_v4l2_ops.start(v, 2));
    assert_int_equal(fk.nbuf, 4);
    hal_frame f[3];
    assert_ok(hal_v4l2_ops.dequeue(v, &f[0], 10));
    assert_ok(hal_v4l2_ops.dequeue(v, &f[1], 10));
    assert_int_equal(hal_v4l2_ops.dequeue(v, &f[2], 10), HAL_ESTATE);
    assert_ok(hal_v4l2_ops.requeue(v, &f[0]));
    assert_int_equal(hal_v4l2_ops.requeue(v, &f[0]), HAL_EINVAL);
    assert_ok(hal_v4l2_ops.dequeue(v, &f[2], 10));
    fk.stall = true;
    assert_ok(hal_v4l2_ops.requeue(v, &f[1]));
    assert_int_equal(hal_v4l2_ops.dequeue(v, &f[1], 0), HAL_EAGAIN);
    assert_int_equal(hal_v4l2_ops.dequeue(v, &f[1], 5), HAL_ETIMEDOUT);
    fk.stall = false;
    assert_ok(hal_v4l2_ops.dequeue(v, &f[1], 5));
    assert_int_equal(hal_v4l2_ops.start(v, 2), HAL_EBUSY);
    assert_ok(hal_v4l2_ops.stop(v));
    assert_int_equal(hal_v4l2_ops.stop(v), HAL_ESTATE);
    hal_v4l2_ops.close(v);
}

static void test_v4l2_negotiates_the_listed_format_nearest_in_depth(void **state)
{
    fake_reset();
    fk.list[0] = V4L2_PIX_FMT_GREY;
    fk.list[1] = V4L2_PIX_FMT_Y12P;
    fk.nlist = 2;
    hal_camera_format want = {0, 0, HAL_PIX_Y16, 12}; /* Y12, not offered: GREY by default */
    hal_v4l2 *v = open_fake(&want);
    assert_int_equal(want.format, HAL_PIX_Y12P);
    assert_int_equal(want.bit_depth, 12);
    hal_v4l2_ops.close(v);
    fk.list[0] = V4L2_PIX_FMT_RGB24; /* nothing we read */
    fk.nlist = 1;
    init_on_seam(v, FK_PATH);
    assert_int_equal(hal_v4l2_ops.open(v, &want), HAL_EINVAL);
    assert_int_equal(v->fd, -1);
}

static void test_v4l2_sets_manual_exposure_and_gain_in_driver_units(void **state)
{
    fake_reset();
    hal_camera_format want = {0, 0, HAL_PIX_Y8, 8};
    hal_v4l2 *v = open_fake(&want);
    assert_ok(hal_v4l2_ops.set_exposure(v, 4000, 2.0f));
    assert_int_equal(fk.exposure_auto, V4L2_EXPOSURE_MANUAL);
    assert_int_equal(fk.exposure, 40);
    assert_int_equal(fk.gain, 32); /* unity = the control's default, 16 */
    v->gain_unity = 20.0;
    assert_ok(hal_v4l2_ops.set_exposure(v, 16667, 1.5f));
    assert_int_equal(fk.exposure, 167);
    assert_int_equal(fk.gain, 30);
    assert_int_equal(hal_v4l2_ops.set_exposure(v, 2000000, 1.0f), HAL_EINVAL); /* > 10000 units */
    assert_int_equal(hal_v4l2_ops.set_exposure(v, 4000, 100.0f), HAL_EINVAL);  /* > 255 units */
    assert_int_equal(hal_v4l2_ops.set_exposure(v, 4000, NAN), HAL_EINVAL);
    assert_int_equal(fk.exposure, 167); /* refused settings change nothing */
    hal_v4l2_ops.close(v);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_v4l2_fourccs_map_to_hal_formats_and_back),
        cmocka_unit_test(test_v4l2_exposure_is_in_100_us_units_rounded),
        cmocka_unit_test_setup_teardown(test_v4l2_missing_or_non_v4l2_devices_give_enodev, NULL, teardown),
        cmocka_unit_test_setup_teardown(test_v4l2_lends_driver_buffers_in_place, NULL, teardown),
        cmocka_unit_test_setup_teardown(test_v4l2_flags_corrupt_and_dropped_frames, NULL, teardown),
        cmocka_unit_test_setup_teardown(test_v4l2_a_timestamp_out_of_range_is_no_time, NULL, teardown),
        cmocka_unit_test_setup_teardown(test_v4l2_lends_at_most_n_buffers_and_times_out, NULL, teardown),
        cmocka_unit_test_setup_teardown(test_v4l2_negotiates_the_listed_format_nearest_in_depth, NULL, teardown),
        cmocka_unit_test_setup_teardown(test_v4l2_sets_manual_exposure_and_gain_in_driver_units, NULL, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
