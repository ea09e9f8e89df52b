/*
 * The libcamera camera backend: a C++17 shim (hal/src/libcamera/shim.cpp) behind this C
 * interface, built when pkg-config finds libcamera (HAVE_LIBCAMERA); without it every
 * call fails with "this build has no libcamera" and the list is empty.
 *
 *   open      the camera (by id, or the first), acquired, configured for one raw or
 *             mono stream (StreamRole::Raw) at the size asked, in the format nearest:
 *             R8 -> HAL_PIX_Y8, R10 / R12 -> HAL_PIX_Y16 at 10 / 12 bits,
 *             R10_CSI2P -> HAL_PIX_Y10P, YUYV -> HAL_PIX_YUYV; *want gets what was granted.
 *   exposure  manual exposure time (us) and analogue gain, through the controls of the
 *             libcamera release built against (0.0.x: AeEnable = false, ExposureTime,
 *             AnalogueGain; the names sit in one place in the shim, for later releases).
 *   start(n)  n buffers from libcamera's FrameBufferAllocator, each plane mmap'ed once,
 *             one request per buffer, all queued, camera started with the controls.
 *   dequeue   waits up to timeout_ms for a completed request: libcamera's thread hands
 *             the request to the queue, and the frame lent is the mapped plane itself
 *             (no copy). FrameError -> HAL_FRAME_ERR_CORRUPT; gaps in the sequence ->
 *             HAL_FRAME_ERR_DROPPED; timestamp_us: the sensor's timestamp (start of
 *             exposure, CLOCK_MONOTONIC); pattern_index HAL_PATTERN_UNKNOWN (hal/sync.h
 *             assigns it). Timeout: HAL_ETIMEDOUT (0: HAL_EAGAIN).
 *   requeue   the request is reused with its buffer and queued again.
 * With no camera, open fails with HAL_ENODEV and "libcamera found no camera".
 * The context is created by hal_libcamera_create and freed by hal_libcamera_destroy
 * (which closes it); the CameraManager lives as long as the context.
 */
#ifndef WOUNDSCAN_HAL_LIBCAMERA_H
#define WOUNDSCAN_HAL_LIBCAMERA_H

#include <stdbool.h>
#include <stddef.h>

#include "hal/hal.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hal_libcamera hal_libcamera;

/* True when the build has libcamera. */
bool hal_libcamera_available(void);

/* Starts a CameraManager and calls fn(ctx, id, model) for each camera. Returns 0 (also
 * with no camera), or HAL_ENODEV / HAL_EIO with the reason in err. */
int hal_libcamera_list(void (*fn)(void *ctx, const char *id, const char *model), void *ctx,
                       char *err, size_t errlen);

/* A context for the camera with this id (NULL or "": the first), the CameraManager
 * started. Returns 0, or HAL_ENODEV ("libcamera found no camera", or no such id, or no
 * libcamera in the build) / HAL_ENOMEM / HAL_EIO with the reason in err. */
int hal_libcamera_create(const char *id, hal_libcamera **out, char *err, size_t errlen);
void hal_libcamera_destroy(hal_libcamera *c);

/* The reason of the context's last failure ("" if none). */
const char *hal_libcamera_error(const hal_libcamera *c);

extern const hal_camera_ops hal_libcamera_ops;   /* ctx = the hal_libcamera */

#ifdef __cplusplus
}
#endif

#endif
