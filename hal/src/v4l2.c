/*
 * The V4L2 camera backend (hal/v4l2.h): streaming capture over mmap'ed buffers, frames
 * lent in place. Written from the V4L2 API documentation (VIDIOC_QUERYCAP, S_FMT,
 * ENUM_FMT, QUERYCTRL, S_CTRL, REQBUFS, QUERYBUF, QBUF, DQBUF, STREAMON/OFF).
 */
#include "hal/v4l2.h"
#include "hal/sys.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <linux/videodev2.h>

/* Newer than some distributions' kernel headers (Debian 12 ships 6.1). */
#ifndef V4L2_PIX_FMT_Y10P
#define V4L2_PIX_FMT_Y10P v4l2_fourcc('Y', '1', '0', 'P')
#endif
#ifndef V4L2_PIX_FMT_Y12P
#define V4L2_PIX_FMT_Y12P v4l2_fourcc('Y', '1', '2', 'P')
#endif

static int vfail(hal_v4l2 *v, int code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(v->err, sizeof v->err, fmt, ap);
    va_end(ap);
    return code;
}

/* every system call goes through the seam (hal/sys.h) */
#define xioctl(fd, req, arg) hal_sys_xioctl(v->sys, (fd), (req), (arg))
#define SYS(call, ...) v->sys.ops->call(v->sys.ctx, __VA_ARGS__)

/* ---- formats ---------------------------------------------------------------------------- */

static const struct {
    uint32_t fourcc;
    hal_pixfmt format;
    int bit_depth;
} formats[] = {
    {V4L2_PIX_FMT_GREY, HAL_PIX_Y8, 8},     {V4L2_PIX_FMT_Y10, HAL_PIX_Y16, 10},
    {V4L2_PIX_FMT_Y12, HAL_PIX_Y16, 12},    {V4L2_PIX_FMT_Y16, HAL_PIX_Y16, 16},
    {V4L2_PIX_FMT_Y10P, HAL_PIX_Y10P, 10},  {V4L2_PIX_FMT_Y12P, HAL_PIX_Y12P, 12},
    {V4L2_PIX_FMT_YUYV, HAL_PIX_YUYV, 8},
};
#define NFORMATS (sizeof formats / sizeof formats[0])

int hal_v4l2_format_from_fourcc(uint32_t fourcc, hal_pixfmt *format, int *bit_depth)
{
    for (size_t i = 0; i < NFORMATS; i++) {
        if (formats[i].fourcc == fourcc) {
            if (format != NULL) *format = formats[i].format;
            if (bit_depth != NULL) *bit_depth = formats[i].bit_depth;
            return 0;
        }
    }
    return HAL_EINVAL;
}

uint32_t hal_v4l2_fourcc(hal_pixfmt format, int bit_depth)
{
    switch (format) {
    case HAL_PIX_Y8: return V4L2_PIX_FMT_GREY;
    case HAL_PIX_Y16:
        return bit_depth == 10 ? V4L2_PIX_FMT_Y10 : bit_depth == 12 ? V4L2_PIX_FMT_Y12
                                                                    : V4L2_PIX_FMT_Y16;
    case HAL_PIX_Y10P: return V4L2_PIX_FMT_Y10P;
    case HAL_PIX_Y12P: return V4L2_PIX_FMT_Y12P;
    case HAL_PIX_YUYV: return V4L2_PIX_FMT_YUYV;
    default: return 0;
    }
}

int32_t hal_v4l2_exposure_units(uint32_t exposure_us)
{
    uint32_t u = (exposure_us + 50u) / 100u;
    if (exposure_us > UINT32_MAX - 50u) {
        u = UINT32_MAX / 100u;
    }
    return u < 1u ? 1 : (int32_t)u;
}

void hal_v4l2_init(hal_v4l2 *v, const char *device)
{
    memset(v, 0, sizeof *v);
    snprintf(v->device, sizeof v->device, "%s", device != NULL ? device : "");
    v->fd = -1;
    v->sys = hal_sys_kernel();
}

/* ---- open ----------------------------------------------------------------------------------- */

static int try_format(hal_v4l2 *v, uint32_t fourcc, int width, int height, struct v4l2_format *got)
{
    memset(got, 0, sizeof *got);
    got->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    got->fmt.pix.width = width > 0 ? (uint32_t)width : 0u;
    got->fmt.pix.height = height > 0 ? (uint32_t)height : 0u;
    got->fmt.pix.pixelformat = fourcc;
    got->fmt.pix.field = V4L2_FIELD_NONE;
    if (xioctl(v->fd, VIDIOC_S_FMT, got) < 0) {
        return errno == EBUSY ? HAL_EBUSY : HAL_EINVAL;
    }
    return hal_v4l2_format_from_fourcc(got->fmt.pix.pixelformat, NULL, NULL);
}

/* The listed format we support whose bit depth is nearest to want_depth, or 0. */
static uint32_t nearest_listed(hal_v4l2 *v, int want_depth)
{
    uint32_t best = 0;
    int best_d = 1000;
    for (uint32_t i = 0; i < 256; i++) {
        struct v4l2_fmtdesc d;
        memset(&d, 0, sizeof d);
        d.index = i;
        d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        if (xioctl(v->fd, VIDIOC_ENUM_FMT, &d) < 0) {
            break;
        }
        int depth;
        if (hal_v4l2_format_from_fourcc(d.pixelformat, NULL, &depth) == 0) {
            int dd = abs(depth - want_depth);
            if (dd < best_d) {
                best_d = dd;
                best = d.pixelformat;
            }
        }
    }
    return best;
}

static void query_controls(hal_v4l2 *v)
{
    struct v4l2_queryctrl q;
    memset(&q, 0, sizeof q);
    q.id = V4L2_CID_EXPOSURE_ABSOLUTE;
    v->has_exposure = xioctl(v->fd, VIDIOC_QUERYCTRL, &q) == 0 &&
                      !(q.flags & V4L2_CTRL_FLAG_DISABLED);
    v->exposure_min = q.minimum;
    v->exposure_max = q.maximum;
    memset(&q, 0, sizeof q);
    q.id = V4L2_CID_EXPOSURE_AUTO;
    v->has_exposure_auto = xioctl(v->fd, VIDIOC_QUERYCTRL, &q) == 0 &&
                           !(q.flags & V4L2_CTRL_FLAG_DISABLED);
    const uint32_t gains[2] = {V4L2_CID_ANALOGUE_GAIN, V4L2_CID_GAIN};
    v->gain_cid = 0;
    for (int i = 0; i < 2 && v->gain_cid == 0; i++) {
        memset(&q, 0, sizeof q);
        q.id = gains[i];
        if (xioctl(v->fd, VIDIOC_QUERYCTRL, &q) == 0 && !(q.flags & V4L2_CTRL_FLAG_DISABLED)) {
            v->gain_cid = gains[i];
            v->gain_min = q.minimum;
            v->gain_max = q.maximum;
            v->gain_default = q.default_value;
        }
    }
}

static void close_fd(hal_v4l2 *v)
{
    if (v->fd >= 0) {
        SYS(close, v->fd);
    }
    v->fd = -1;
}

static int v4_open(void *ctx, hal_camera_format *want)
{
    hal_v4l2 *v = ctx;
    if (v == NULL || want == NULL) {
        return HAL_EINVAL;
    }
    if (v->fd >= 0) {
        return vfail(v, HAL_EBUSY, "%s: already open", v->device);
    }
    int fd = SYS(open, v->device, O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        int e = errno;
        int code = (e == ENOENT || e == ENXIO || e == ENODEV || e == ENOTDIR) ? HAL_ENODEV
                 : e == EBUSY ? HAL_EBUSY : HAL_EIO;
        return vfail(v, code, "%s: cannot open: %s", v->device, strerror(e));
    }
    v->fd = fd;
    struct stat st;
    if (SYS(fstat, fd, &st) != 0 || !S_ISCHR(st.st_mode)) {
        close_fd(v);
        return vfail(v, HAL_ENODEV, "%s: not a device node", v->device);
    }
    struct v4l2_capability cap;
    memset(&cap, 0, sizeof cap);
    if (xioctl(fd, VIDIOC_QUERYCAP, &cap) < 0) {
        int e = errno;
        close_fd(v);
        return vfail(v, HAL_ENODEV, "%s: not a V4L2 device (VIDIOC_QUERYCAP: %s)", v->device,
                     strerror(e));
    }
    uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
    if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING)) {
        close_fd(v);
        return vfail(v, HAL_ENODEV, "%s: no single-planar streaming video capture", v->device);
    }
    struct v4l2_format f;
    uint32_t fourcc = hal_v4l2_fourcc(want->format, want->bit_depth);
    int e = fourcc != 0 ? try_format(v, fourcc, want->width, want->height, &f) : HAL_EINVAL;
    if (e == HAL_EBUSY) {
        close_fd(v);
        return vfail(v, HAL_EBUSY, "%s: busy (VIDIOC_S_FMT)", v->device);
    }
    if (e != 0 || f.fmt.pix.pixelformat != fourcc) {
        /* not granted as asked: the device's own list, nearest in bit depth */
        uint32_t alt = nearest_listed(v, want->bit_depth);
        if (alt != 0 && (e != 0 || alt != f.fmt.pix.pixelformat)) {
            struct v4l2_format f2;
            uint32_t substitute = e == 0 ? f.fmt.pix.pixelformat : 0;
            if (try_format(v, alt, want->width, want->height, &f2) == 0) {
                f = f2;
                e = 0;
            } else if (substitute != 0) {
                e = try_format(v, substitute, want->width, want->height, &f);
            }
        }
    }
    if (e) {
        close_fd(v);
        return vfail(v, e == HAL_EBUSY ? HAL_EBUSY : HAL_EINVAL,
                     "%s: offers none of GREY, Y10, Y12, Y16, Y10P, Y12P, YUYV", v->device);
    }
    hal_v4l2_format_from_fourcc(f.fmt.pix.pixelformat, &v->format, &v->bit_depth);
    v->fourcc = f.fmt.pix.pixelformat;
    v->width = (int)f.fmt.pix.width;
    v->height = (int)f.fmt.pix.height;
    size_t row = hal_row_bytes(v->format, v->width);
    size_t stride = f.fmt.pix.bytesperline != 0 ? f.fmt.pix.bytesperline : row;
    if (v->width < 1 || v->height < 1 || stride < row || stride > (size_t)INT32_MAX) {
        close_fd(v);
        return vfail(v, HAL_EINVAL, "%s: the driver gave an unusable format (%dx%d, %zu bytes a row)",
                     v->device, v->width, v->height, stride);
    }
    v->stride = (int)stride;
    v->image_bytes = stride * (size_t)(v->height - 1) + row;
    query_controls(v);
    want->width = v->width;
    want->height = v->height;
    want->format = v->format;
    want->bit_depth = v->bit_depth;
    return 0;
}

/* ---- exposure and gain ------------------------------------------------------------------- */

static int set_ctrl(hal_v4l2 *v, uint32_t id, int32_t value)
{
    struct v4l2_control c;
    memset(&c, 0, sizeof c);
    c.id = id;
    c.value = value;
    return xioctl(v->fd, VIDIOC_S_CTRL, &c) < 0 ? -errno : 0;
}

static int v4_set_exposure(void *ctx, uint32_t exposure_us, float gain)
{
    hal_v4l2 *v = ctx;
    if (v == NULL || v->fd < 0) {
        return HAL_ESTATE;
    }
    if (!(isfinite(gain) && gain >= 0.0f)) {
        return vfail(v, HAL_EINVAL, "%s: gain %g is not finite and >= 0", v->device, (double)gain);
    }
    if (!v->has_exposure) {
        return vfail(v, HAL_EINVAL, "%s: no V4L2_CID_EXPOSURE_ABSOLUTE control", v->device);
    }
    int32_t units = hal_v4l2_exposure_units(exposure_us);
    if (units < v->exposure_min || units > v->exposure_max) {
        return vfail(v, HAL_EINVAL, "%s: exposure %u us (%d x 100 us) is outside %lld..%lld",
                     v->device, exposure_us, units, (long long)v->exposure_min,
                     (long long)v->exposure_max);
    }
    int64_t gv = 0;
    if (v->gain_cid != 0) {
        double unity = v->gain_unity > 0 ? v->gain_unity : (double)v->gain_default;
        double g = round((double)gain * unity);
        if (!(g >= (double)v->gain_min && g <= (double)v->gain_max)) {
            return vfail(v, HAL_EINVAL, "%s: gain %g (%.0f driver units) is outside %lld..%lld",
                         v->device, (double)gain, g, (long long)v->gain_min,
                         (long long)v->gain_max);
        }
        gv = (int64_t)g;
    } else if (gain != 1.0f) {
        return vfail(v, HAL_EINVAL, "%s: no gain control, so only gain 1 is possible", v->device);
    }
    int e = 0;
    if (v->has_exposure_auto) {
        e = set_ctrl(v, V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL);
    }
    if (e == 0) e = set_ctrl(v, V4L2_CID_EXPOSURE_ABSOLUTE, units);
    if (e == 0 && v->gain_cid != 0) e = set_ctrl(v, v->gain_cid, (int32_t)gv);
    if (e) {
        return vfail(v, e == -EBUSY ? HAL_EBUSY : e == -EINVAL || e == -ERANGE ? HAL_EINVAL : HAL_EIO,
                     "%s: VIDIOC_S_CTRL: %s", v->device, strerror(-e));
    }
    v->exposure_us = exposure_us;
    return 0;
}

/* ---- streaming --------------------------------------------------------------------------- */

static void release_buffers(hal_v4l2 *v)
{
    for (int i = 0; i < HAL_V4L2_MAX_BUFFERS; i++) {
        if (v->buf[i].start != NULL) {
            SYS(munmap, v->buf[i].start, v->buf[i].length);
        }
        v->buf[i].start = NULL;
        v->buf[i].length = 0;
        v->buf[i].lent = false;
    }
    if (v->nbuffers > 0 && v->fd >= 0) {
        struct v4l2_requestbuffers rb;
        memset(&rb, 0, sizeof rb);
        rb.count = 0;
        rb.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        rb.memory = V4L2_MEMORY_MMAP;
        (void)xioctl(v->fd, VIDIOC_REQBUFS, &rb);
    }
    v->nbuffers = 0;
    v->lend_limit = 0;
    v->lent = 0;
}

static int queue_buffer(hal_v4l2 *v, int index)
{
    struct v4l2_buffer b;
    memset(&b, 0, sizeof b);
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = (uint32_t)index;
    return xioctl(v->fd, VIDIOC_QBUF, &b) < 0 ? -errno : 0;
}

static int v4_start(void *ctx, int nbuffers)
{
    hal_v4l2 *v = ctx;
    if (v == NULL || v->fd < 0) {
        return HAL_ESTATE;
    }
    if (v->streaming) {
        return vfail(v, HAL_EBUSY, "%s: already streaming", v->device);
    }
    if (nbuffers < 1 || nbuffers > HAL_V4L2_MAX_BUFFERS) {
        return vfail(v, HAL_EINVAL, "%s: %d buffers; 1 to %d", v->device, nbuffers,
                     HAL_V4L2_MAX_BUFFERS);
    }
    struct v4l2_requestbuffers rb;
    memset(&rb, 0, sizeof rb);
    rb.count = (uint32_t)nbuffers;
    rb.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    rb.memory = V4L2_MEMORY_MMAP;
    if (xioctl(v->fd, VIDIOC_REQBUFS, &rb) < 0) {
        int e = errno;
        return vfail(v, e == EBUSY ? HAL_EBUSY : e == ENOMEM ? HAL_ENOMEM : HAL_EINVAL,
                     "%s: VIDIOC_REQBUFS: %s", v->device, strerror(e));
    }
    v->nbuffers = (int)rb.count;
    if (rb.count < 1 || rb.count > HAL_V4L2_MAX_BUFFERS) {
        release_buffers(v);
        return vfail(v, HAL_ENOMEM, "%s: the driver granted %u buffers", v->device, rb.count);
    }
    for (int i = 0; i < v->nbuffers; i++) {
        struct v4l2_buffer b;
        memset(&b, 0, sizeof b);
        b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        b.memory = V4L2_MEMORY_MMAP;
        b.index = (uint32_t)i;
        if (xioctl(v->fd, VIDIOC_QUERYBUF, &b) < 0) {
            int e = errno;
            release_buffers(v);
            return vfail(v, HAL_EIO, "%s: VIDIOC_QUERYBUF: %s", v->device, strerror(e));
        }
        void *p = SYS(mmap, NULL, b.length, PROT_READ, MAP_SHARED, v->fd, (off_t)b.m.offset);
        if (p == MAP_FAILED) {
            int e = errno;
            release_buffers(v);
            return vfail(v, HAL_ENOMEM, "%s: mmap of buffer %d: %s", v->device, i, strerror(e));
        }
        v->buf[i].start = p;
        v->buf[i].length = b.length;
        if (b.length < v->image_bytes) {
            release_buffers(v);
            return vfail(v, HAL_EIO, "%s: buffer %d holds %u bytes, a frame needs %zu", v->device,
                         i, b.length, v->image_bytes);
        }
    }
    for (int i = 0; i < v->nbuffers; i++) {
        int e = queue_buffer(v, i);
        if (e) {
            release_buffers(v);
            return vfail(v, HAL_EIO, "%s: VIDIOC_QBUF: %s", v->device, strerror(-e));
        }
    }
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctl(v->fd, VIDIOC_STREAMON, &type) < 0) {
        int e = errno;
        release_buffers(v);
        return vfail(v, HAL_EIO, "%s: VIDIOC_STREAMON: %s", v->device, strerror(e));
    }
    v->lend_limit = nbuffers < v->nbuffers ? nbuffers : v->nbuffers;
    v->lent = 0;
    v->streaming = true;
    v->have_sequence = false;
    return 0;
}

static int64_t now_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static int v4_dequeue(void *ctx, hal_frame *frame, int timeout_ms)
{
    hal_v4l2 *v = ctx;
    if (v == NULL || !v->streaming) {
        return HAL_ESTATE;
    }
    if (frame == NULL) {
        return HAL_EINVAL;
    }
    if (v->lent >= v->lend_limit) {
        return vfail(v, HAL_ESTATE, "%s: all %d buffers are lent; requeue one", v->device, v->lent);
    }
    struct pollfd pfd = {v->fd, POLLIN, 0};
    int r = SYS(poll, &pfd, 1, timeout_ms < 0 ? 0 : timeout_ms);
    if (r < 0) {
        return errno == EINTR ? HAL_EINTR : vfail(v, HAL_EIO, "%s: poll: %s", v->device, strerror(errno));
    }
    if (r == 0) {
        return timeout_ms > 0 ? HAL_ETIMEDOUT : HAL_EAGAIN;
    }
    if ((pfd.revents & (POLLERR | POLLHUP | POLLNVAL)) && !(pfd.revents & POLLIN)) {
        return vfail(v, (pfd.revents & POLLHUP) ? HAL_ENODEV : HAL_EIO,
                     "%s: the device reports %s (poll)", v->device,
                     (pfd.revents & POLLHUP) ? "it is gone" : "an error");
    }
    struct v4l2_buffer b;
    memset(&b, 0, sizeof b);
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (SYS(ioctl, v->fd, VIDIOC_DQBUF, &b) < 0) {
        int e = errno;
        if (e == EAGAIN) {
            return HAL_EAGAIN;
        }
        if (e == EINTR) {
            return HAL_EINTR;
        }
        return vfail(v, e == ENODEV ? HAL_ENODEV : HAL_EIO, "%s: VIDIOC_DQBUF: %s", v->device, strerror(e));
    }
    if (b.index >= (uint32_t)v->nbuffers || v->buf[b.index].lent) {
        return vfail(v, HAL_EIO, "%s: VIDIOC_DQBUF gave buffer %u, not one of ours", v->device,
                     b.index);
    }
    uint32_t flags = 0;
    if (b.flags & V4L2_BUF_FLAG_ERROR) flags |= HAL_FRAME_ERR_CORRUPT;
    if (b.bytesused < v->image_bytes) flags |= HAL_FRAME_ERR_CORRUPT;
    if (v->have_sequence && b.sequence != v->last_sequence + 1u) flags |= HAL_FRAME_ERR_DROPPED;
    v->have_sequence = true;
    v->last_sequence = b.sequence;

    int64_t ts;
    /* a driver's time that is no time (negative, microseconds out of range, or beyond
     * what int64 microseconds hold) counts as none */
    bool usable = b.timestamp.tv_sec >= 0 && b.timestamp.tv_sec < INT64_MAX / 1000000 - 1 &&
                  b.timestamp.tv_usec >= 0 && b.timestamp.tv_usec < 1000000;
    if (usable && (b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) {
        ts = (int64_t)b.timestamp.tv_sec * 1000000 + (int64_t)b.timestamp.tv_usec;
        if ((b.flags & V4L2_BUF_FLAG_TSTAMP_SRC_MASK) == V4L2_BUF_FLAG_TSTAMP_SRC_EOF) {
            ts -= (int64_t)v->exposure_us;
        }
    } else {
        ts = now_us() - (int64_t)v->exposure_us; /* no usable driver time: the nearest we have */
    }
    memset(frame, 0, sizeof *frame);
    frame->data = v->buf[b.index].start;
    frame->size = b.bytesused <= v->buf[b.index].length ? b.bytesused : v->buf[b.index].length;
    frame->width = v->width;
    frame->height = v->height;
    frame->stride = v->stride;
    frame->format = v->format;
    frame->bit_depth = v->bit_depth;
    frame->black_level = v->black_level;
    frame->sequence = b.sequence;
    frame->timestamp_us = ts;
    frame->pattern_index = HAL_PATTERN_UNKNOWN;
    frame->flags = flags;
    frame->buffer_index = (int)b.index;
    v->buf[b.index].lent = true;
    v->lent++;
    return 0;
}

static int v4_requeue(void *ctx, const hal_frame *frame)
{
    hal_v4l2 *v = ctx;
    if (v == NULL || !v->streaming) {
        return HAL_ESTATE;
    }
    if (frame == NULL || frame->buffer_index < 0 || frame->buffer_index >= v->nbuffers ||
        !v->buf[frame->buffer_index].lent) {
        return HAL_EINVAL;
    }
    int e = queue_buffer(v, frame->buffer_index);
    if (e) {
        return vfail(v, e == -ENODEV ? HAL_ENODEV : HAL_EIO, "%s: VIDIOC_QBUF: %s", v->device, strerror(-e));
    }
    v->buf[frame->buffer_index].lent = false;
    v->lent--;
    return 0;
}

static int v4_stop(void *ctx)
{
    hal_v4l2 *v = ctx;
    if (v == NULL || !v->streaming) {
        return HAL_ESTATE;
    }
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    int r = xioctl(v->fd, VIDIOC_STREAMOFF, &type);
    int e = errno;
    release_buffers(v);
    v->streaming = false;
    return r < 0 ? vfail(v, HAL_EIO, "%s: VIDIOC_STREAMOFF: %s", v->device, strerror(e)) : 0;
}

static void v4_close(void *ctx)
{
    hal_v4l2 *v = ctx;
    if (v == NULL) {
        return;
    }
    if (v->streaming) {
        (void)v4_stop(v);
    }
    close_fd(v);
}

const hal_camera_ops hal_v4l2_ops = {
    v4_open, v4_set_exposure, v4_start, v4_dequeue, v4_requeue, v4_stop, v4_close, NULL, NULL,
};
