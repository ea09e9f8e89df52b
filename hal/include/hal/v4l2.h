/*
 * The Linux V4L2 camera backend: single-planar video capture with streaming I/O over
 * mmap'ed driver buffers, and manual exposure. No frame is copied: a dequeued
 * hal_frame's data points into the driver buffer, which goes back to the driver with
 * requeue.
 *
 *   formats   V4L2 GREY -> HAL_PIX_Y8 (8 bits); Y10, Y12 -> HAL_PIX_Y16 at 10, 12 bits
 *             (16-bit little-endian words, value in the low bits); Y16 -> HAL_PIX_Y16 at
 *             16 bits; Y10P -> HAL_PIX_Y10P; Y12P -> HAL_PIX_Y12P (MIPI packed);
 *             YUYV -> HAL_PIX_YUYV (a colour webcam: the decoder reads its luma, every
 *             second byte, in place).
 *   syscalls  open, close, fstat, ioctl, mmap, munmap and poll go through v->sys
 *             (hal/sys.h): the kernel unless a test or an emulated driver
 *             (host-sim's v4l2emu) is put there between hal_v4l2_init and open.
 *   open      opens the device node (O_NONBLOCK), checks VIDIOC_QUERYCAP for video
 *             capture and streaming, and sets the format nearest to *want: the fourcc of
 *             want's format and bit depth, else the device's listed format
 *             (VIDIOC_ENUM_FMT) closest in bit depth; *want gets what was granted.
 *             Missing node, or not a V4L2 capture device: HAL_ENODEV; busy: HAL_EBUSY;
 *             no supported format: HAL_EINVAL.
 *   exposure  V4L2_CID_EXPOSURE_AUTO set to manual (when the control exists), then
 *             V4L2_CID_EXPOSURE_ABSOLUTE in units of 100 us (rounded to nearest, at least
 *             1); gain through V4L2_CID_ANALOGUE_GAIN, or V4L2_CID_GAIN, as
 *             round(gain * gain_unity) driver units. A value outside the control's range,
 *             or no exposure control: HAL_EINVAL (nothing is clamped silently).
 *   start(n)  VIDIOC_REQBUFS n mmap buffers (1..HAL_V4L2_MAX_BUFFERS), VIDIOC_QUERYBUF
 *             and mmap each, VIDIOC_QBUF all, VIDIOC_STREAMON. The driver may grant a
 *             different count; at most min(n, granted) frames are lent at once.
 *   dequeue   poll() up to timeout_ms (HAL_EAGAIN for timeout 0 with nothing ready,
 *             HAL_ETIMEDOUT after a timeout, HAL_EINTR on a signal; POLLERR: HAL_EIO,
 *             POLLHUP: HAL_ENODEV), then VIDIOC_DQBUF (ENODEV, an unplugged device:
 *             HAL_ENODEV; EAGAIN, EINTR: HAL_EAGAIN, HAL_EINTR; else HAL_EIO).
 *             V4L2_BUF_FLAG_ERROR or fewer bytes than the image needs ->
 *             HAL_FRAME_ERR_CORRUPT; a gap in the driver's sequence numbers ->
 *             HAL_FRAME_ERR_DROPPED. timestamp_us is the buffer's CLOCK_MONOTONIC time
 *             (the HAL clock) at start of exposure: an end-of-frame timestamp has the
 *             set exposure subtracted; a buffer with no monotonic time, or with one
 *             that is no time (negative, its microseconds outside 0..999999, or too
 *             large for int64 microseconds), gets the time of the dequeue less the
 *             exposure. pattern_index is HAL_PATTERN_UNKNOWN (the
 *             session's sync assigns it). All buffers lent: HAL_ESTATE.
 *   requeue   VIDIOC_QBUF of the frame's buffer; HAL_EINVAL if it was not lent.
 *   stop      VIDIOC_STREAMOFF, munmap, VIDIOC_REQBUFS 0 (lent frames become invalid).
 * Multi-planar devices (V4L2_CAP_VIDEO_CAPTURE_MPLANE only) are refused with HAL_ENODEV.
 */
#ifndef WOUNDSCAN_HAL_V4L2_H
#define WOUNDSCAN_HAL_V4L2_H

#include <stddef.h>
#include <stdint.h>
#include <stdbool.h>

#include "hal/hal.h"
#include "hal/sys.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HAL_V4L2_MAX_BUFFERS 32

typedef struct hal_v4l2_buffer {
    void *start;     /* the mmap'ed buffer, NULL when not mapped */
    size_t length;
    bool lent;       /* dequeued by the caller, not yet requeued */
} hal_v4l2_buffer;

typedef struct hal_v4l2 {
    /* configuration: set by hal_v4l2_init, may be changed before open */
    char device[256];      /* device node, e.g. "/dev/video0" */
    int black_level;       /* copied into every frame (V4L2 does not report it); 0 */
    double gain_unity;     /* driver gain units for gain 1; <= 0 (the default): the
                              gain control's default value */
    hal_sys sys;           /* the system calls (hal_sys_kernel() by default) */

    /* private: the backend's state */
    int fd;                /* -1 when closed */
    uint32_t fourcc;
    int width, height, stride;
    size_t image_bytes;    /* stride * (height - 1) + one row: what a full frame needs */
    hal_pixfmt format;
    int bit_depth;
    uint32_t gain_cid;     /* 0 when the device has no gain control */
    int64_t gain_min, gain_max, gain_default;
    bool has_exposure, has_exposure_auto;
    int64_t exposure_min, exposure_max;   /* 100 us units */
    uint32_t exposure_us;  /* last set exposure */
    int nbuffers, lend_limit, lent;
    hal_v4l2_buffer buf[HAL_V4L2_MAX_BUFFERS];
    bool streaming, have_sequence;
    uint32_t last_sequence;
    char err[256];         /* the reason of the last failure */
} hal_v4l2;

extern const hal_camera_ops hal_v4l2_ops;

/* Sets defaults for the device node (copied; truncated at 255 bytes). */
void hal_v4l2_init(hal_v4l2 *v, const char *device);

/* The HAL format and bit depth of a V4L2 fourcc. Returns 0 or HAL_EINVAL (unsupported). */
int hal_v4l2_format_from_fourcc(uint32_t fourcc, hal_pixfmt *format, int *bit_depth);

/* The V4L2 fourcc for a HAL format at a bit depth (Y16 at 10 -> Y10, at 12 -> Y12, else
 * Y16; Y8 -> GREY; Y10P, Y12P), or 0 when there is none. */
uint32_t hal_v4l2_fourcc(hal_pixfmt format, int bit_depth);

/* V4L2_CID_EXPOSURE_ABSOLUTE's value for an exposure: 100 us units, rounded to nearest,
 * at least 1. */
int32_t hal_v4l2_exposure_units(uint32_t exposure_us);

#ifdef __cplusplus
}
#endif

#endif /* WOUNDSCAN_HAL_V4L2_H */
