/*
 * The HAL's shared pieces: status names, pixel access for every frame format, and the
 * Linux monotonic clock.
 */
#include "hal/hal.h"

#include <time.h>

const char *hal_strerror(int status)
{
    switch (status) {
    case HAL_OK: return "success";
    case HAL_EIO: return "device I/O error";
    case HAL_EAGAIN: return "no frame ready";
    case HAL_EINTR: return "interrupted";
    case HAL_ENOMEM: return "out of buffers";
    case HAL_EBUSY: return "device busy";
    case HAL_ENODEV: return "no such device";
    case HAL_EINVAL: return "invalid argument or format";
    case HAL_ETIMEDOUT: return "timed out waiting for a frame";
    case HAL_EEND: return "end of the recorded sequence";
    case HAL_ESTATE: return "not valid in this state";
    case HAL_EFORMAT: return "malformed data";
    default: return "unknown HAL error";
    }
}

size_t hal_row_bytes(hal_pixfmt format, int width)
{
    size_t w = width > 0 ? (size_t)width : 0u;
    switch (format) {
    case HAL_PIX_Y8: return w;
    case HAL_PIX_Y16: return 2u * w;
    /* packed formats come in whole groups (a partial last group keeps its low-bits
     * byte at the group's end, where hal_frame_pixel reads it) */
    case HAL_PIX_Y10P: return (w + 3u) / 4u * 5u;
    case HAL_PIX_Y12P: return (w + 1u) / 2u * 3u;
    case HAL_PIX_YUYV: return (w + 1u) / 2u * 4u; /* whole Y0 U Y1 V groups */
    default: return 0;
    }
}

uint16_t hal_frame_pixel(const hal_frame *f, int x, int y)
{
    const uint8_t *row = f->data + (size_t)y * (size_t)f->stride;
    switch (f->format) {
    case HAL_PIX_Y8:
        return row[x];
    case HAL_PIX_Y16:
        return (uint16_t)(row[2 * x] | (row[2 * x + 1] << 8));
    case HAL_PIX_Y10P: {
        const uint8_t *g = row + (x / 4) * 5;
        int k = x % 4;
        return (uint16_t)((g[k] << 2) | ((g[4] >> (2 * k)) & 0x3));
    }
    case HAL_PIX_Y12P: {
        const uint8_t *g = row + (x / 2) * 3;
        int k = x % 2;
        return (uint16_t)((g[k] << 4) | ((g[2] >> (4 * k)) & 0xf));
    }
    case HAL_PIX_YUYV:
        return row[2 * x];
    default:
        return 0;
    }
}

static int64_t mono_now(void *ctx)
{
    (void)ctx;
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static void mono_sleep(void *ctx, int64_t us)
{
    (void)ctx;
    if (us <= 0) {
        return;
    }
    struct timespec ts = {(time_t)(us / 1000000), (long)(us % 1000000) * 1000};
    nanosleep(&ts, NULL);
}

const hal_clock_ops hal_clock_monotonic_ops = {mono_now, mono_sleep};
