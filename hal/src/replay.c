/*
 * The replay camera: a recorded capture played through the HAL camera operations, so
 * that the firmware measures a capture exactly as it measures the live camera. Frames
 * are loaded from their files when dequeued, into one of the n buffers given at start.
 */
#include "hal_priv.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define DEFAULT_FRAME_INTERVAL_US 33333

int hal_pack_row(hal_pixfmt format, const uint16_t *s, int width, uint8_t *out)
{
    if (s == NULL || out == NULL || width < 1) {
        return HAL_EINVAL;
    }
    unsigned limit = format == HAL_PIX_Y8 || format == HAL_PIX_YUYV ? 256u : format == HAL_PIX_Y10P ? 1024u
                   : format == HAL_PIX_Y12P ? 4096u : 65536u;
    for (int i = 0; i < width; i++) {
        if (s[i] >= limit) {
            return HAL_EINVAL;
        }
    }
    size_t w = (size_t)width;
    switch (format) {
    case HAL_PIX_Y8:
        for (size_t i = 0; i < w; i++) out[i] = (uint8_t)s[i];
        return 0;
    case HAL_PIX_YUYV:
        /* luma in every second byte; neutral chroma (128) between; an odd width's last
         * pair is padded with a black pixel */
        for (size_t i = 0; i < (w + 1) / 2 * 2; i++) {
            out[2 * i] = i < w ? (uint8_t)s[i] : 0u;
            out[2 * i + 1] = 128u;
        }
        return 0;
    case HAL_PIX_Y16:
        for (size_t i = 0; i < w; i++) {
            out[2 * i] = (uint8_t)(s[i] & 0xffu);
            out[2 * i + 1] = (uint8_t)(s[i] >> 8);
        }
        return 0;
    case HAL_PIX_Y10P:
        /* 4 pixels: their high 8 bits, then one byte of low 2-bit pairs, pixel 0 lowest */
        for (size_t g = 0; g < (w + 3) / 4; g++) {
            uint8_t *o = out + 5 * g, low = 0;
            for (size_t k = 0; k < 4; k++) {
                unsigned v = 4 * g + k < w ? s[4 * g + k] : 0u;
                o[k] = (uint8_t)(v >> 2);
                low = (uint8_t)(low | (v & 3u) << (2 * k));
            }
            o[4] = low;
        }
        return 0;
    case HAL_PIX_Y12P:
        /* 2 pixels: their high 8 bits, then one byte of low nibbles, pixel 0 lowest */
        for (size_t g = 0; g < (w + 1) / 2; g++) {
            uint8_t *o = out + 3 * g;
            unsigned a = s[2 * g], b = 2 * g + 1 < w ? s[2 * g + 1] : 0u;
            o[0] = (uint8_t)(a >> 4);
            o[1] = (uint8_t)(b >> 4);
            o[2] = (uint8_t)((a & 0xfu) | (b & 0xfu) << 4);
        }
        return 0;
    default:
        return HAL_EINVAL;
    }
}

void hal_replay_init(hal_replay *r, const hal_capture *cap)
{
    memset(r, 0, sizeof *r);
    r->cap = cap;
    r->gain = 1.0f;
}

static void release_buffers(hal_replay *r)
{
    for (int i = 0; i < HAL_REPLAY_MAX_BUFFERS; i++) {
        free(r->buf[i]);
        r->buf[i] = NULL;
        r->busy[i] = false;
    }
    free(r->scratch);
    r->scratch = NULL;
    r->nbuffers = 0;
    r->lent = 0;
    r->started = false;
}

static bool format_holds(hal_pixfmt f, int bit_depth)
{
    switch (f) {
    case HAL_PIX_Y8: return bit_depth == 8;
    case HAL_PIX_Y16: return true;
    case HAL_PIX_Y10P: return bit_depth == 10;
    case HAL_PIX_Y12P: return bit_depth == 12;
    default: return false;
    }
}

static int rp_open(void *ctx, hal_camera_format *want)
{
    hal_replay *r = ctx;
    if (r == NULL || r->cap == NULL) {
        return HAL_ENODEV;
    }
    if (r->opened) {
        return HAL_EBUSY;
    }
    int e = hal_capture_validate(r->cap, r->err, sizeof r->err);
    if (e) {
        return e;
    }
    const hal_capture *c = r->cap;
    hal_pixfmt f = c->bit_depth == 8 ? HAL_PIX_Y8 : HAL_PIX_Y16;
    if (want != NULL && format_holds(want->format, c->bit_depth)) {
        f = want->format;
    }
    r->format = f;
    r->stride = (int)hal_row_bytes(f, c->width);
    r->frame_bytes = (size_t)r->stride * (size_t)c->height;
    if (want != NULL) {
        want->width = c->width;
        want->height = c->height;
        want->format = f;
        want->bit_depth = c->bit_depth;
    }
    r->opened = true;
    r->next = 0;
    return 0;
}

static int rp_set_exposure(void *ctx, uint32_t exposure_us, float gain)
{
    hal_replay *r = ctx;
    if (r == NULL || !r->opened) {
        return HAL_ESTATE;
    }
    if (!(isfinite(gain) && gain >= 0.0f)) {
        return HAL_EINVAL;
    }
    r->exposure_us = exposure_us;
    r->gain = gain;
    return 0;
}

static int rp_start(void *ctx, int nbuffers)
{
    hal_replay *r = ctx;
    if (r == NULL || !r->opened) {
        return HAL_ESTATE;
    }
    if (r->started) {
        return HAL_EBUSY;
    }
    if (nbuffers < 1 || nbuffers > HAL_REPLAY_MAX_BUFFERS) {
        return HAL_EINVAL;
    }
    /* the buffers (and the unpacked frame, when the format needs packing) are allocated
     * when first lent: a session that hands each frame back before taking the next
     * touches one buffer, not nbuffers */
    r->nbuffers = nbuffers;
    r->lent = 0;
    r->next = 0;
    r->unread = false;
    r->started = true;
    return 0;
}

static void lend(hal_replay *r, hal_frame *frame, int b, int k, const uint8_t *data, size_t size);

static int rp_dequeue(void *ctx, hal_frame *frame, int timeout_ms)
{
    (void)timeout_ms;
    hal_replay *r = ctx;
    if (r == NULL || !r->started) {
        return HAL_ESTATE;
    }
    if (frame == NULL) {
        return HAL_EINVAL;
    }
    r->err[0] = '\0';
    const hal_capture *c = r->cap;
    if (r->next >= c->nframes) {
        return HAL_EEND;
    }
    if (r->lent >= r->nbuffers) {
        return HAL_ESTATE;
    }
    int b = 0;
    while (r->busy[b]) {
        b++;
    }
    if (r->unread) {
        lend(r, frame, b, r->next++, NULL, 0);
        return 0;
    }
    if (r->buf[b] == NULL) {
        /* uint16_t-aligned: a Y16 frame on a little-endian host is loaded in place */
        r->buf[b] = malloc((r->frame_bytes + 1) / 2 * 2);
        if (r->buf[b] == NULL) {
            return HAL_ENOMEM;
        }
    }
    /* Y16 is little-endian 16-bit: on such a host the loaded samples are the frame */
    const uint16_t one = 1;
    uint8_t first;
    memcpy(&first, &one, 1);
    bool in_place = r->format == HAL_PIX_Y16 && first == 1 &&
                    r->stride == 2 * c->width;
    if (!in_place && r->scratch == NULL) {
        r->scratch = malloc((size_t)c->width * (size_t)c->height * sizeof *r->scratch);
        if (r->scratch == NULL) {
            return HAL_ENOMEM;
        }
    }
    int k = r->next++;
    int e = hal_capture_load_frame(c, k, in_place ? (uint16_t *)(void *)r->buf[b] : r->scratch,
                                   r->err, sizeof r->err);
    if (e) {
        return e;
    }
    for (int j = 0; !in_place && j < c->height; j++) {
        e = hal_pack_row(r->format, r->scratch + (size_t)j * (size_t)c->width, c->width,
                         r->buf[b] + (size_t)j * (size_t)r->stride);
        if (e) {
            snprintf(r->err, sizeof r->err, "%s: a sample does not fit the frame format",
                     c->frames[k].file);
            return HAL_EFORMAT;
        }
    }
    lend(r, frame, b, k, r->buf[b], r->frame_bytes);
    return 0;
}

static int rp_set_unread(void *ctx, bool unread)
{
    hal_replay *r = ctx;
    if (r == NULL || !r->opened) {
        return HAL_ESTATE;
    }
    r->unread = unread;
    return 0;
}

/* Lends buffer b as frame k (data NULL: without samples). */
static void lend(hal_replay *r, hal_frame *frame, int b, int k, const uint8_t *data, size_t size)
{
    const hal_capture *c = r->cap;
    double t = c->frames[k].t_us;
    memset(frame, 0, sizeof *frame);
    frame->data = data;
    frame->size = size;
    frame->width = c->width;
    frame->height = c->height;
    frame->stride = r->stride;
    frame->format = r->format;
    frame->bit_depth = c->bit_depth;
    frame->black_level = c->black_level;
    frame->sequence = (uint32_t)k;
    frame->timestamp_us = t >= 0 ? (int64_t)llround(t) : (int64_t)k * DEFAULT_FRAME_INTERVAL_US;
    frame->pattern_index = k;
    frame->flags = 0;
    frame->buffer_index = b;
    r->busy[b] = true;
    r->lent++;
}

static int rp_requeue(void *ctx, const hal_frame *frame)
{
    hal_replay *r = ctx;
    if (r == NULL || !r->started) {
        return HAL_ESTATE;
    }
    if (frame == NULL || frame->buffer_index < 0 || frame->buffer_index >= r->nbuffers ||
        !r->busy[frame->buffer_index] ||
        (frame->data != NULL && frame->data != r->buf[frame->buffer_index])) {
        return HAL_EINVAL;
    }
    r->busy[frame->buffer_index] = false;
    r->lent--;
    return 0;
}

static int rp_stop(void *ctx)
{
    hal_replay *r = ctx;
    if (r == NULL || !r->started) {
        return HAL_ESTATE;
    }
    release_buffers(r);
    return 0;
}

static void rp_close(void *ctx)
{
    hal_replay *r = ctx;
    if (r == NULL) {
        return;
    }
    release_buffers(r);
    r->opened = false;
}

static const char *rp_why(void *ctx)
{
    return ((hal_replay *)ctx)->err;
}

const hal_camera_ops hal_replay_ops = {
    rp_open, rp_set_exposure, rp_start, rp_dequeue, rp_requeue, rp_stop, rp_close, rp_why,
    rp_set_unread,
};
