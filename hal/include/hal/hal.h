/*
 * WoundScan's hardware abstraction: where frames come from and where patterns go.
 *
 * Hardware is a table of operations with a context pointer (the littlefs lfs_config
 * idiom). Backends fill the table: the capture directory (hal/capture.h: replay a
 * recorded capture), host-sim (a rendered scene, and a fault-injecting wrapper around
 * any camera), Linux V4L2 and libcamera, a framebuffer projector.
 *
 * Frames are not copied: dequeue lends the caller a driver buffer (an mmap'ed V4L2
 * buffer, a libcamera FrameBuffer plane, a replayed file's memory) described by a
 * hal_frame; the caller hands it back with requeue, as soon as the decoder has taken
 * it. A backend started with N buffers lends at most N frames at once.
 *
 * Every operation returns 0 or a negative HAL_E* status.
 */
#ifndef WOUNDSCAN_HAL_H
#define WOUNDSCAN_HAL_H

#include <stddef.h>
#include <stdint.h>
#include <stdbool.h>

#include "pdecore/pattern.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- status codes ------------------------------------------------------------------ */
enum hal_status {
    HAL_OK = 0,
    HAL_EIO = -5,         /* the device failed (V4L2 EIO, a broken file) */
    HAL_EAGAIN = -11,     /* nothing ready yet; try again (non-blocking dequeue) */
    HAL_EINTR = -4,       /* interrupted by a signal; try again */
    HAL_ENOMEM = -12,     /* buffers could not be had */
    HAL_EBUSY = -16,      /* already streaming, or opened elsewhere */
    HAL_ENODEV = -19,     /* no such device */
    HAL_EINVAL = -22,     /* a bad argument or an unsupported format */
    HAL_ETIMEDOUT = -110, /* no frame within the timeout */
    HAL_EEND = -200,      /* a recorded sequence has no more frames */
    HAL_ESTATE = -201,    /* the call is not valid in the current state */
    HAL_EFORMAT = -202    /* malformed data (a capture, a frame file) */
};

/* A constant English name of a HAL status code; never NULL. */
const char *hal_strerror(int status);

/* ---- frames -------------------------------------------------------------------------- */
typedef enum hal_pixfmt {
    HAL_PIX_Y8 = 1,      /* one byte per pixel */
    HAL_PIX_Y16 = 2,     /* 16-bit little-endian per pixel, value in the low bit_depth bits */
    HAL_PIX_Y10P = 3,    /* MIPI RAW10 packed: 4 pixels in 5 bytes (4 high bytes, then low 2-bit pairs) */
    HAL_PIX_Y12P = 4,    /* MIPI RAW12 packed: 2 pixels in 3 bytes (2 high bytes, then low nibbles) */
    HAL_PIX_YUYV = 5     /* YUV 4:2:2 interleaved Y0 U Y1 V: the luma is every second byte
                            (8 bits); chroma is ignored */
} hal_pixfmt;

/* error flags of a frame */
#define HAL_FRAME_ERR_CORRUPT 0x1u   /* the driver flagged the buffer (V4L2_BUF_FLAG_ERROR) */
#define HAL_FRAME_ERR_DROPPED 0x2u   /* one or more frames were lost before this one */
#define HAL_FRAME_ERR_LATE 0x4u      /* exposure started later than requested */

#define HAL_PATTERN_UNKNOWN (-1)

typedef struct hal_frame {
    const uint8_t *data;   /* first byte of row 0; owned by the backend until requeued */
    size_t size;           /* bytes valid at data */
    int width, height;     /* pixels */
    int stride;            /* bytes from one row to the next */
    hal_pixfmt format;
    int bit_depth;         /* meaningful bits, 8..16 */
    int black_level;       /* pixel value of no light */
    uint32_t sequence;     /* the driver's frame counter (gaps mean drops) */
    int64_t timestamp_us;  /* start of exposure, on the HAL clock */
    int pattern_index;     /* index into the projected pattern set that the sync says this
                              frame shows, or HAL_PATTERN_UNKNOWN */
    uint32_t flags;        /* HAL_FRAME_ERR_* */
    int buffer_index;      /* the backend's buffer id, for requeue */
} hal_frame;

/* ---- camera ------------------------------------------------------------------------ */
typedef struct hal_camera_format {
    int width, height;
    hal_pixfmt format;
    int bit_depth;
} hal_camera_format;

typedef struct hal_camera_ops {
    /* Opens the device and negotiates the format nearest to *want; writes what was
     * granted back into *want. */
    int (*open)(void *ctx, hal_camera_format *want);
    /* Manual exposure (microseconds) and analogue gain (1 = unity). */
    int (*set_exposure)(void *ctx, uint32_t exposure_us, float gain);
    /* Allocates/maps nbuffers buffers and starts streaming. */
    int (*start)(void *ctx, int nbuffers);
    /* Waits up to timeout_ms (0: do not wait) for the next frame and lends it. */
    int (*dequeue)(void *ctx, hal_frame *frame, int timeout_ms);
    /* Hands a lent frame's buffer back to the backend. */
    int (*requeue)(void *ctx, const hal_frame *frame);
    int (*stop)(void *ctx);
    void (*close)(void *ctx);
    /* Optional (NULL when the backend has no words for it): the reason of the last
     * failed call, one line naming the file or device and what was wrong ("" when there
     * is none); valid until the next call. */
    const char *(*why)(void *ctx);
    /* Optional (NULL: every frame comes with its samples): unread true says the frames
     * dequeued from now on will not be read (the decoder passes over their pattern), so
     * the backend may lend them without samples (data NULL, size 0; all other fields as
     * usual), false that they will be read again; start resets it to false. Returns 0. */
    int (*set_unread)(void *ctx, bool unread);
} hal_camera_ops;

typedef struct hal_camera {
    const hal_camera_ops *ops;
    void *ctx;
} hal_camera;

/* ---- projector ------------------------------------------------------------------------ */
typedef struct hal_projector_ops {
    /* Takes the pattern set the capture will show: the backend renders (or uploads) each
     * pattern's image, linearised for its own gamma, before the sequence starts. */
    int (*load)(void *ctx, const pde_pattern *patterns, int count);
    /* Shows pattern k (0 <= k < count) from the next vertical blank. */
    int (*show)(void *ctx, int k);
    /* Dark output. */
    int (*blank)(void *ctx);
    /* When pattern k was last put on the light path, on the HAL clock; HAL_ESTATE if
     * it has not been shown. */
    int (*shown_at)(void *ctx, int k, int64_t *t_us);
    void (*close)(void *ctx);
} hal_projector_ops;

typedef struct hal_projector {
    const hal_projector_ops *ops;
    void *ctx;
} hal_projector;

/* ---- clock --------------------------------------------------------------------------- */
typedef struct hal_clock_ops {
    int64_t (*now_us)(void *ctx);            /* monotonic microseconds */
    void (*sleep_us)(void *ctx, int64_t us);
} hal_clock_ops;

typedef struct hal_clock {
    const hal_clock_ops *ops;
    void *ctx;
} hal_clock;

/* The Linux monotonic clock (CLOCK_MONOTONIC). */
extern const hal_clock_ops hal_clock_monotonic_ops;

/* ---- pixel access (for backends, tests and the PNG report; the decoder reads frames
 * in place itself) ------------------------------------------------------------------- */

/* The value of pixel (x, y) of a frame, in [0, 2^bit_depth). */
uint16_t hal_frame_pixel(const hal_frame *f, int x, int y);

/* Bytes of one row of `width` pixels in a format. */
size_t hal_row_bytes(hal_pixfmt format, int width);

#ifdef __cplusplus
}
#endif

#endif /* WOUNDSCAN_HAL_H */
