/*
 * Projector-to-camera sync for cameras that do not know what the projector shows (V4L2,
 * libcamera): a pair of wrappers, one around the projector and one around the camera,
 * that names the pattern each frame saw from the projector's own report of when it put
 * a pattern out (hal_projector_ops.shown_at: a DRM page-flip event, an fbdev vsync, an
 * emulator's blank) plus the latency measured once per device by
 * `woundscan calibrate-latency` (the time from that report to the light reaching the
 * camera's next exposure).
 *
 * A frame whose pattern_index the camera already gives (the simulator's sync word, a
 * replayed capture) passes unchanged. Otherwise, after show(k): a frame whose exposure
 * starts at or after shown_at(k) + latency_us gets pattern_index k; an earlier frame
 * gets the previously shown pattern (HAL_SYNC_EARLIER when there was none), which the
 * session skips as stale. Before any show, frames get HAL_SYNC_EARLIER.
 *
 * Both wrappers share one hal_sync, which must outlive them; the inner camera and
 * projector must outlive it. Errors are the inner objects'.
 */
#ifndef WOUNDSCAN_HAL_SYNC_H
#define WOUNDSCAN_HAL_SYNC_H

#include <stdint.h>

#include "hal/hal.h"

#ifdef __cplusplus
extern "C" {
#endif

/* pattern_index of a frame that shows an image from before the first show() */
#define HAL_SYNC_EARLIER (-2)

typedef struct hal_sync {
    hal_camera camera;        /* the inner camera */
    hal_projector projector;  /* the inner projector */
    int64_t latency_us;       /* projector report to light in the camera, >= 0 */
    /* private */
    int current, previous;    /* last and last-but-one show(k), -1 none/blank */
    uint32_t assigned;        /* frames given a pattern index by the sync */
} hal_sync;

void hal_sync_init(hal_sync *s, hal_camera camera, hal_projector projector, int64_t latency_us);

extern const hal_camera_ops hal_sync_camera_ops;
extern const hal_projector_ops hal_sync_projector_ops;

hal_camera hal_sync_camera(hal_sync *s);
hal_projector hal_sync_projector(hal_sync *s);

#ifdef __cplusplus
}
#endif

#endif
