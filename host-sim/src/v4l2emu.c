/*
 * The emulated V4L2 capture driver (sim/v4l2emu.h), written from the V4L2 API's
 * description of a single-planar mmap streaming capture device.
 */
#include "sim/v4l2emu.h"
#include "sim/util.h"

#include "hal/capture.h"
#include "hal/v4l2.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/sysmacros.h>

#include <linux/videodev2.h>

#ifndef V4L2_PIX_FMT_Y10P
#define V4L2_PIX_FMT_Y10P v4l2_fourcc('Y', '1', '0', 'P')
#endif
#ifndef V4L2_PIX_FMT_Y12P
#define V4L2_PIX_FMT_Y12P v4l2_fourcc('Y', '1', '2', 'P')
#endif

#define EXPOSURE_MAX 10000
#define GAIN_UNITY 16
#define GAIN_MAX 1024

const char *const sim_v4l2emu_fault_names[SIM_V4L2EMU_NFAULTS] = {
    "drop", "buferr", "short", "eintr", "eagain", "pollerr", "eio", "unplug",
};

void sim_v4l2emu_config_none(sim_v4l2emu_config *c)
{
    memset(c, 0, sizeof *c);
    for (int i = 0; i < SIM_V4L2EMU_NFAULTS; i++) {
        c->fault[i].at = -1;
    }
}

static int parse_count(const char *v, int lo, int hi, int *out)
{
    char *end;
    errno = 0;
    long n = strtol(v, &end, 10);
    if (*v == '\0' || *end != '\0' || errno != 0 || n < lo || n > hi) {
        return -1;
    }
    *out = (int)n;
    return 0;
}

static uint32_t fourcc_named(const char *s, size_t n)
{
    static const struct { const char *name; uint32_t fourcc; } names[] = {
        {"GREY", V4L2_PIX_FMT_GREY}, {"Y10", V4L2_PIX_FMT_Y10},   {"Y12", V4L2_PIX_FMT_Y12},
        {"Y16", V4L2_PIX_FMT_Y16},   {"Y10P", V4L2_PIX_FMT_Y10P}, {"Y12P", V4L2_PIX_FMT_Y12P},
        {"YUYV", V4L2_PIX_FMT_YUYV},
    };
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        if (strlen(names[i].name) == n && strncmp(names[i].name, s, n) == 0) {
            return names[i].fourcc;
        }
    }
    return 0;
}

int sim_v4l2emu_option(sim_v4l2emu_config *c, const char *tok, char *err, size_t errlen)
{
    const char *eq = strchr(tok, '=');
    if (eq == NULL) {
        return 0;
    }
    size_t klen = (size_t)(eq - tok);
    const char *v = eq + 1;
    for (int i = 0; i < SIM_V4L2EMU_NFAULTS; i++) {
        if (strlen(sim_v4l2emu_fault_names[i]) != klen ||
            strncmp(tok, sim_v4l2emu_fault_names[i], klen) != 0) {
            continue;
        }
        sim_v4l2emu_knob k = {-1, 0};
        char buf[64];
        snprintf(buf, sizeof buf, "%s", v);
        char *save = NULL;
        int bad = strlen(v) >= sizeof buf || v[0] == '\0';
        for (char *p = strtok_r(buf, "+", &save); p != NULL && !bad; p = strtok_r(NULL, "+", &save)) {
            if (p[0] == '@') {
                bad = parse_count(p + 1, 0, 1000000, &k.at);
            } else if (p[0] == '%') {
                bad = parse_count(p + 1, 1, 1000000, &k.every);
            } else {
                bad = 1;
            }
        }
        if (bad) {
            sim_fail(err, errlen, "v4l2emu: %s: expected @FRAME or %%EVERY (joined by +)", tok);
            return -1;
        }
        c->fault[i] = k;
        return 1;
    }
    if (klen == 3 && strncmp(tok, "fmt", 3) == 0) {
        c->nformats = 0;
        for (const char *p = v; *p != '\0';) {
            size_t n = strcspn(p, "+");
            uint32_t f = fourcc_named(p, n);
            if (f == 0 || c->nformats >= SIM_V4L2EMU_MAX_FORMATS) {
                sim_fail(err, errlen, "v4l2emu: %s: formats are GREY, Y10, Y12, Y16, Y10P, Y12P, YUYV", tok);
                return -1;
            }
            c->formats[c->nformats++] = f;
            p += n + (p[n] == '+');
        }
        if (c->nformats == 0) {
            sim_fail(err, errlen, "v4l2emu: %s: name a format", tok);
            return -1;
        }
        return 1;
    }
    if ((klen == 5 && strncmp(tok, "grant", 5) == 0) || (klen == 9 && strncmp(tok, "grant_min", 9) == 0)) {
        int n;
        if (parse_count(v, 1, SIM_V4L2EMU_MAX_BUFFERS, &n) != 0) {
            sim_fail(err, errlen, "v4l2emu: %s: expected 1 to %d buffers", tok, SIM_V4L2EMU_MAX_BUFFERS);
            return -1;
        }
        c->grant_min = n;
        if (klen == 5) {
            c->grant_max = n;
        }
        return 1;
    }
    return 0;
}

void sim_v4l2emu_init(sim_v4l2emu *e, hal_camera sensor, int width, int height, int bits,
                      const sim_v4l2emu_config *cfg)
{
    memset(e, 0, sizeof *e);
    e->sensor = sensor;
    e->width = width;
    e->height = height;
    e->bits = bits;
    if (cfg != NULL) {
        e->cfg = *cfg;
    } else {
        sim_v4l2emu_config_none(&e->cfg);
    }
    if (e->cfg.nformats == 0) {
        uint32_t *f = e->cfg.formats;
        int n = 0;
        f[n++] = V4L2_PIX_FMT_GREY;
        f[n++] = bits == 10 ? V4L2_PIX_FMT_Y10 : bits == 12 ? V4L2_PIX_FMT_Y12 : V4L2_PIX_FMT_Y16;
        if (bits == 10) {
            f[n++] = V4L2_PIX_FMT_Y10P;
        }
        if (bits == 12) {
            f[n++] = V4L2_PIX_FMT_Y12P;
        }
        f[n++] = V4L2_PIX_FMT_YUYV;
        e->cfg.nformats = n;
    }
    if (e->cfg.grant_min < 1) {
        e->cfg.grant_min = 2;
    }
    if (e->cfg.grant_max < 1 || e->cfg.grant_max > SIM_V4L2EMU_MAX_BUFFERS) {
        e->cfg.grant_max = SIM_V4L2EMU_MAX_BUFFERS;
    }
    e->exposure = 40;
    e->exposure_auto = V4L2_EXPOSURE_APERTURE_PRIORITY;
    e->gain = GAIN_UNITY;
}

static void free_buffers(sim_v4l2emu *e)
{
    for (int i = 0; i < SIM_V4L2EMU_MAX_BUFFERS; i++) {
        free(e->mem[i]);
        e->mem[i] = NULL;
    }
    e->nbuf = 0;
    e->nq = 0;
}

static void sensor_close(sim_v4l2emu *e)
{
    if (e->sensor_open) {
        e->sensor.ops->close(e->sensor.ctx);
        e->sensor_open = false;
    }
}

void sim_v4l2emu_free(sim_v4l2emu *e)
{
    free_buffers(e);
    sensor_close(e);
}

const uint8_t *sim_v4l2emu_buffer(const sim_v4l2emu *e, int i)
{
    return i >= 0 && i < e->nbuf ? e->mem[i] : NULL;
}

static bool fires(const sim_v4l2emu_knob *k, unsigned long index)
{
    return (k->at >= 0 && index == (unsigned long)k->at) ||
           (k->every > 0 && (index + 1) % (unsigned long)k->every == 0);
}

static bool fault(sim_v4l2emu *e, int which, unsigned long index)
{
    if (fires(&e->cfg.fault[which], index)) {
        e->fired[which]++;
        return true;
    }
    return false;
}

/* ---- formats -------------------------------------------------------------------------------- */

static bool offered(const sim_v4l2emu *e, uint32_t fourcc)
{
    for (int i = 0; i < e->cfg.nformats; i++) {
        if (e->cfg.formats[i] == fourcc) {
            return true;
        }
    }
    return false;
}

/* the frame layout of a fourcc (its row bytes come from hal_row_bytes) */
static void layout(const sim_v4l2emu *e, uint32_t fourcc, hal_pixfmt *hf, int *bits)
{
    if (hal_v4l2_format_from_fourcc(fourcc, hf, bits) != 0) {
        *hf = HAL_PIX_Y8;
        *bits = 8;
    }
    if (*hf == HAL_PIX_Y16) {
        *bits = e->bits;
    }
}

static void fill_format(sim_v4l2emu *e, struct v4l2_format *f, bool set)
{
    uint32_t pick = offered(e, f->fmt.pix.pixelformat) ? f->fmt.pix.pixelformat : e->cfg.formats[0];
    hal_pixfmt hf;
    int bits;
    layout(e, pick, &hf, &bits);
    uint32_t bpl = ((uint32_t)hal_row_bytes(hf, e->width) + 7u) & ~7u;
    memset(&f->fmt.pix, 0, sizeof f->fmt.pix);
    f->fmt.pix.width = (uint32_t)e->width;
    f->fmt.pix.height = (uint32_t)e->height;
    f->fmt.pix.pixelformat = pick;
    f->fmt.pix.field = V4L2_FIELD_NONE;
    f->fmt.pix.bytesperline = bpl;
    f->fmt.pix.sizeimage = bpl * (uint32_t)e->height;
    f->fmt.pix.colorspace = pick == V4L2_PIX_FMT_YUYV ? V4L2_COLORSPACE_SRGB : V4L2_COLORSPACE_RAW;
    if (set) {
        e->fourcc = pick;
        e->hf = hf;
        e->hbits = bits;
        e->bpl = bpl;
        e->sizeimage = f->fmt.pix.sizeimage;
    }
}

/* ---- the emulated DMA --------------------------------------------------------------------- */

/* Takes one frame from the sensor; into buf (or nowhere, for a dropped frame).
 * Returns 0, or -errno. */
static int capture_frame(sim_v4l2emu *e, uint8_t *buf, hal_frame *meta)
{
    hal_frame f;
    int rc = e->sensor.ops->dequeue(e->sensor.ctx, &f, 1000);
    if (rc != 0) {
        return rc == HAL_EAGAIN ? -EAGAIN : rc == HAL_EINTR ? -EINTR : -EIO;
    }
    if (buf != NULL) {
        for (int y = 0; y < e->height; y++) {
            const uint8_t *src = f.data + (size_t)y * (size_t)f.stride;
            uint8_t *dst = buf + (size_t)y * e->bpl;
            if (e->fourcc == V4L2_PIX_FMT_YUYV) {
                for (int x = 0; x < e->width; x++) {
                    dst[2 * x] = src[x];
                    dst[2 * x + 1] = 128u;
                }
            } else {
                memcpy(dst, src, hal_row_bytes(f.format, f.width));
            }
        }
    }
    *meta = f;
    e->sensor.ops->requeue(e->sensor.ctx, &f);
    return 0;
}

static int open_sensor(sim_v4l2emu *e)
{
    if (e->sensor_open) {
        return 0;
    }
    hal_camera_format want = {e->width, e->height, e->hf == HAL_PIX_YUYV ? HAL_PIX_Y8 : e->hf,
                              e->hbits};
    if (e->sensor.ops->open(e->sensor.ctx, &want) != 0 || want.width != e->width ||
        want.height != e->height ||
        want.format != (e->hf == HAL_PIX_YUYV ? HAL_PIX_Y8 : e->hf)) {
        return -EIO;
    }
    e->sensor_open = true;
    return 0;
}

static int set_sensor_exposure(sim_v4l2emu *e)
{
    if (!e->sensor_open || e->exposure_auto != V4L2_EXPOSURE_MANUAL) {
        return 0;
    }
    int rc = e->sensor.ops->set_exposure(e->sensor.ctx, (uint32_t)e->exposure * 100u,
                                         (float)e->gain / (float)GAIN_UNITY);
    return rc ? -EINVAL : 0;
}

/* ---- ioctls ------------------------------------------------------------------------------- */

static int do_ioctl(sim_v4l2emu *e, unsigned long req, void *arg)
{
    if (e->unplugged) {
        return -ENODEV;
    }
    switch (req) {
    case VIDIOC_QUERYCAP: {
        struct v4l2_capability *c = arg;
        memset(c, 0, sizeof *c);
        snprintf((char *)c->driver, sizeof c->driver, "v4l2emu");
        snprintf((char *)c->card, sizeof c->card, "WoundScan simulated sensor");
        snprintf((char *)c->bus_info, sizeof c->bus_info, "platform:v4l2emu");
        c->device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
        c->capabilities = c->device_caps | V4L2_CAP_DEVICE_CAPS;
        return 0;
    }
    case VIDIOC_ENUM_FMT: {
        struct v4l2_fmtdesc *d = arg;
        if (d->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || d->index >= (uint32_t)e->cfg.nformats) {
            return -EINVAL;
        }
        uint32_t idx = d->index;
        memset(d, 0, sizeof *d);
        d->index = idx;
        d->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        d->pixelformat = e->cfg.formats[idx];
        memcpy(d->description, &d->pixelformat, 4);
        return 0;
    }
    case VIDIOC_G_FMT: {
        struct v4l2_format *f = arg;
        if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) {
            return -EINVAL;
        }
        f->fmt.pix.pixelformat = e->fourcc;
        fill_format(e, f, false);
        return 0;
    }
    case VIDIOC_TRY_FMT:
    case VIDIOC_S_FMT: {
        struct v4l2_format *f = arg;
        if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) {
            return -EINVAL;
        }
        if (req == VIDIOC_S_FMT && e->nbuf > 0) {
            return -EBUSY;
        }
        fill_format(e, f, req == VIDIOC_S_FMT);
        return 0;
    }
    case VIDIOC_QUERYCTRL: {
        struct v4l2_queryctrl *q = arg;
        uint32_t id = q->id;
        memset(q, 0, sizeof *q);
        q->id = id;
        q->type = V4L2_CTRL_TYPE_INTEGER;
        q->step = 1;
        if (id == V4L2_CID_EXPOSURE_ABSOLUTE) {
            q->minimum = 1, q->maximum = EXPOSURE_MAX, q->default_value = 40;
        } else if (id == V4L2_CID_EXPOSURE_AUTO) {
            q->type = V4L2_CTRL_TYPE_MENU;
            q->minimum = 0, q->maximum = 3, q->default_value = V4L2_EXPOSURE_APERTURE_PRIORITY;
        } else if (id == V4L2_CID_ANALOGUE_GAIN) {
            q->minimum = GAIN_UNITY, q->maximum = GAIN_MAX, q->default_value = GAIN_UNITY;
        } else {
            return -EINVAL;
        }
        return 0;
    }
    case VIDIOC_G_CTRL:
    case VIDIOC_S_CTRL: {
        struct v4l2_control *c = arg;
        int32_t *slot = c->id == V4L2_CID_EXPOSURE_ABSOLUTE ? &e->exposure
                      : c->id == V4L2_CID_EXPOSURE_AUTO ? &e->exposure_auto
                      : c->id == V4L2_CID_ANALOGUE_GAIN ? &e->gain : NULL;
        if (slot == NULL) {
            return -EINVAL;
        }
        if (req == VIDIOC_G_CTRL) {
            c->value = *slot;
            return 0;
        }
        int lo = c->id == V4L2_CID_EXPOSURE_ABSOLUTE ? 1 : c->id == V4L2_CID_EXPOSURE_AUTO ? 0 : GAIN_UNITY;
        int hi = c->id == V4L2_CID_EXPOSURE_ABSOLUTE ? EXPOSURE_MAX
               : c->id == V4L2_CID_EXPOSURE_AUTO ? 3 : GAIN_MAX;
        if (c->value < lo || c->value > hi) {
            return -ERANGE;
        }
        *slot = c->value;
        return set_sensor_exposure(e);
    }
    case VIDIOC_REQBUFS: {
        struct v4l2_requestbuffers *r = arg;
        if (r->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || r->memory != V4L2_MEMORY_MMAP) {
            return -EINVAL;
        }
        if (e->streaming || e->mapped > 0) {
            return -EBUSY;
        }
        free_buffers(e);
        if (r->count == 0) {
            sensor_close(e);
            return 0;
        }
        if (e->fourcc == 0) {
            struct v4l2_format f;
            memset(&f, 0, sizeof f);
            fill_format(e, &f, true);
        }
        int n = (int)r->count < e->cfg.grant_min ? e->cfg.grant_min : (int)r->count;
        if (n > e->cfg.grant_max) {
            n = e->cfg.grant_max;
        }
        e->len = e->sizeimage;
        for (int i = 0; i < n; i++) {
            e->mem[i] = calloc(1, e->len);
            if (e->mem[i] == NULL) {
                free_buffers(e);
                return -ENOMEM;
            }
        }
        int rc = open_sensor(e);
        if (rc == 0) {
            rc = set_sensor_exposure(e);
        }
        if (rc) {
            free_buffers(e);
            return rc;
        }
        e->nbuf = n;
        r->count = (uint32_t)n;
        return 0;
    }
    case VIDIOC_QUERYBUF: {
        struct v4l2_buffer *b = arg;
        if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b->index >= (uint32_t)e->nbuf) {
            return -EINVAL;
        }
        uint32_t idx = b->index;
        memset(b, 0, sizeof *b);
        b->index = idx;
        b->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        b->memory = V4L2_MEMORY_MMAP;
        b->length = (uint32_t)e->len;
        b->m.offset = idx * SIM_V4L2EMU_OFFSET_STEP;
        return 0;
    }
    case VIDIOC_QBUF: {
        struct v4l2_buffer *b = arg;
        if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b->memory != V4L2_MEMORY_MMAP ||
            b->index >= (uint32_t)e->nbuf) {
            return -EINVAL;
        }
        for (int i = 0; i < e->nq; i++) {
            if (e->fifo[i] == (int)b->index) {
                return -EINVAL;
            }
        }
        e->fifo[e->nq++] = (int)b->index;
        return 0;
    }
    case VIDIOC_DQBUF: {
        struct v4l2_buffer *b = arg;
        if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || !e->streaming) {
            return -EINVAL;
        }
        unsigned long call = e->calls++;
        if (fault(e, SIM_V4L2EMU_EINTR, call)) {
            return -EINTR;
        }
        if (fault(e, SIM_V4L2EMU_EAGAIN, call)) {
            return -EAGAIN;
        }
        if (e->nq == 0) {
            return -EAGAIN;
        }
        hal_frame meta;
        for (int dropped = 0;; dropped++) {
            if (dropped == SIM_V4L2EMU_MAX_DROPS) {
                return -EAGAIN; /* frames keep being dropped: none is ready */
            }
            unsigned long k = e->frames;
            if (fault(e, SIM_V4L2EMU_UNPLUG, k)) {
                e->unplugged = true;
                return -ENODEV;
            }
            bool drop = fault(e, SIM_V4L2EMU_DROP, k), eio = fault(e, SIM_V4L2EMU_EIO, k);
            int rc = capture_frame(e, drop || eio ? NULL : e->mem[e->fifo[0]], &meta);
            if (rc) {
                return rc;
            }
            e->frames++;
            e->sequence++;
            if (eio) {
                return -EIO;
            }
            if (!drop) {
                break;
            }
        }
        unsigned long k = e->frames - 1;
        int idx = e->fifo[0];
        memmove(e->fifo, e->fifo + 1, (size_t)(e->nq - 1) * sizeof e->fifo[0]);
        e->nq--;
        uint32_t idx_u = (uint32_t)idx;
        memset(b, 0, sizeof *b);
        b->index = idx_u;
        b->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        b->memory = V4L2_MEMORY_MMAP;
        b->field = V4L2_FIELD_NONE;
        b->length = (uint32_t)e->len;
        b->m.offset = idx_u * SIM_V4L2EMU_OFFSET_STEP;
        b->bytesused = e->sizeimage;
        b->sequence = e->sequence - 1u;
        b->timestamp.tv_sec = (time_t)(meta.timestamp_us / 1000000);
        b->timestamp.tv_usec = (suseconds_t)(meta.timestamp_us % 1000000);
        b->flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_SOE | V4L2_BUF_FLAG_MAPPED;
        if (fault(e, SIM_V4L2EMU_BUFERR, k)) {
            b->flags |= V4L2_BUF_FLAG_ERROR;
            memset(e->mem[idx] + e->sizeimage / 3, 0xff, e->sizeimage / 3); /* a torn transfer */
        }
        if (fault(e, SIM_V4L2EMU_SHORT, k)) {
            b->bytesused = e->sizeimage / 2;
        }
        return 0;
    }
    case VIDIOC_STREAMON: {
        int *type = arg;
        if (*type != V4L2_BUF_TYPE_VIDEO_CAPTURE || e->nbuf == 0) {
            return -EINVAL;
        }
        if (!e->streaming) {
            if (e->sensor.ops->start(e->sensor.ctx, 4) != 0) {
                return -EIO;
            }
            e->streaming = true;
        }
        return 0;
    }
    case VIDIOC_STREAMOFF: {
        int *type = arg;
        if (*type != V4L2_BUF_TYPE_VIDEO_CAPTURE) {
            return -EINVAL;
        }
        if (e->streaming) {
            e->sensor.ops->stop(e->sensor.ctx);
            e->streaming = false;
        }
        e->nq = 0;
        return 0;
    }
    default:
        return -ENOTTY;
    }
}

/* ---- the seam ------------------------------------------------------------------------------ */

static int s_open(void *ctx, const char *path, int flags)
{
    sim_v4l2emu *e = ctx;
    (void)flags;
    if (strcmp(path, SIM_V4L2EMU_PATH) != 0 || e->unplugged) {
        errno = ENOENT;
        return -1;
    }
    if (e->opened) {
        errno = EBUSY;
        return -1;
    }
    e->opened = true;
    return SIM_V4L2EMU_FD;
}

static int s_close(void *ctx, int fd)
{
    sim_v4l2emu *e = ctx;
    if (fd != SIM_V4L2EMU_FD || !e->opened) {
        errno = EBADF;
        return -1;
    }
    if (e->streaming) {
        e->sensor.ops->stop(e->sensor.ctx);
        e->streaming = false;
    }
    if (e->mapped == 0) {
        free_buffers(e);
    }
    sensor_close(e);
    e->opened = false;
    return 0;
}

static int s_fstat(void *ctx, int fd, struct stat *st)
{
    sim_v4l2emu *e = ctx;
    if (fd != SIM_V4L2EMU_FD || !e->opened) {
        errno = EBADF;
        return -1;
    }
    memset(st, 0, sizeof *st);
    st->st_mode = S_IFCHR | 0660;
    st->st_rdev = makedev(81, 0);
    return 0;
}

static int s_ioctl(void *ctx, int fd, unsigned long request, void *arg)
{
    sim_v4l2emu *e = ctx;
    if (fd != SIM_V4L2EMU_FD || !e->opened) {
        errno = EBADF;
        return -1;
    }
    int r = do_ioctl(e, request, arg);
    if (r < 0) {
        errno = -r;
        return -1;
    }
    return 0;
}

static void *s_mmap(void *ctx, void *addr, size_t length, int prot, int flags, int fd, off_t offset)
{
    sim_v4l2emu *e = ctx;
    (void)addr;
    if (fd != SIM_V4L2EMU_FD || !e->opened) {
        errno = EBADF;
        return MAP_FAILED;
    }
    if (e->unplugged) {
        errno = ENODEV;
        return MAP_FAILED;
    }
    size_t idx = (size_t)offset / SIM_V4L2EMU_OFFSET_STEP;
    if ((size_t)offset % SIM_V4L2EMU_OFFSET_STEP != 0 || idx >= (size_t)e->nbuf ||
        length != e->len || (prot & PROT_WRITE) || !(flags & MAP_SHARED)) {
        errno = EINVAL;
        return MAP_FAILED;
    }
    e->mapped++;
    return e->mem[idx];
}

static int s_munmap(void *ctx, void *addr, size_t length)
{
    sim_v4l2emu *e = ctx;
    for (int i = 0; i < e->nbuf; i++) {
        if (addr == e->mem[i] && length == e->len && e->mapped > 0) {
            e->mapped--;
            return 0;
        }
    }
    errno = EINVAL;
    return -1;
}

static int s_poll(void *ctx, struct pollfd *fds, nfds_t nfds, int timeout_ms)
{
    sim_v4l2emu *e = ctx;
    (void)timeout_ms;
    int ready = 0;
    for (nfds_t i = 0; i < nfds; i++) {
        fds[i].revents = 0;
        if (fds[i].fd != SIM_V4L2EMU_FD || !e->opened) {
            fds[i].revents = POLLNVAL;
        } else if (e->unplugged) {
            fds[i].revents = POLLERR | POLLHUP;
        } else if (e->streaming && fault(e, SIM_V4L2EMU_POLLERR, e->calls)) {
            e->calls++; /* the call that met the error */
            fds[i].revents = POLLERR;
        } else if (e->streaming && e->nq > 0 && (fds[i].events & POLLIN)) {
            fds[i].revents = POLLIN;
        }
        ready += fds[i].revents != 0;
    }
    return ready;
}

static ssize_t s_read(void *ctx, int fd, void *buf, size_t count)
{
    (void)ctx;
    (void)fd;
    (void)buf;
    (void)count;
    errno = EINVAL; /* a V4L2 streaming device is not read */
    return -1;
}

const hal_sys_ops sim_v4l2emu_sys_ops = {s_open, s_close, s_fstat, s_ioctl, s_mmap, s_munmap, s_poll,
                                         s_read};

hal_sys sim_v4l2emu_sys(sim_v4l2emu *e)
{
    hal_sys s = {&sim_v4l2emu_sys_ops, e};
    return s;
}
