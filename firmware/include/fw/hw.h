/*
 * A device with what a live camera does not know by itself: the calibration
 * (--calibration FILE), the projector (--projector fb:/dev/fbN | drm:/dev/dri/cardN),
 * the projector's latency (calibration's projector_latency_us, or --latency-us), and
 * --save-capture DIR. woundscan's measure and calibrate-latency open devices here.
 *
 * fw_hw_open opens the device spec through the backend registry, then:
 *   - a calibration file replaces the device's sensor and calibration (a simulated or
 *     replayed device keeps its annotations and truth); a device without any (a live
 *     V4L2 or libcamera camera) and no file is refused, saying how to give one;
 *   - a projector spec replaces the device's projector; a device without one and no
 *     spec is refused likewise; the projector must be the calibration's size;
 *   - the camera and projector are wrapped in the time sync (hal/sync.h) with the
 *     latency, so frames of a camera that does not know the pattern get it;
 *   - with save_dir, a capture writer (fw/capture_sink.h) is ready for fw_hw_scan_opts.
 * Returns 0 or a negative HAL_E* code with a one-line reason.
 */
#ifndef WOUNDSCAN_FW_HW_H
#define WOUNDSCAN_FW_HW_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "fw/capture_sink.h"
#include "fw/scan.h"
#include "hal/backend.h"
#include "hal/capture.h"
#include "hal/sync.h"

typedef struct fw_hw {
    /* options (fw_hw_init clears them) */
    const char *calibration;    /* file, or NULL */
    const char *projector;      /* "fb:...", "drm:...", or NULL */
    const char *save_dir;       /* or NULL */
    double latency_us;          /* < 0: the calibration's, else 0 */
    bool no_sync;               /* leave camera and projector unwrapped (calibrate-latency) */
    /* state */
    const hal_backend *backend;
    hal_device dev;
    hal_capture *cal;           /* the description in force when a file gave it */
    double cal_latency_us;      /* the calibration file's, NaN when absent */
    hal_projector own_projector;
    hal_sync sync;
    fw_capture_sink *writer;
    fw_sink writer_sink;
    bool open;
} fw_hw;

void fw_hw_init(fw_hw *h);

/* Takes one of --calibration FILE, --projector SPEC, --save-capture DIR, --latency-us N
 * at argv[*i] (advancing *i past its value). Returns 1 when taken, 0 when argv[*i] is
 * not one of them, -1 when its value is missing or bad (the message in err). */
int fw_hw_arg(fw_hw *h, int argc, char **argv, int *i, char *err, size_t errlen);

/* Opens "NAME:ARG" (see above); h->dev is the device. */
int fw_hw_open(fw_hw *h, const char *spec, char *err, size_t errlen);

/* The scan options with the capture writer as the decoder's tee (when saving). */
fw_scan_opts fw_hw_scan_opts(fw_hw *h);

/* After a successful scan: writes the saved capture's manifest (nothing to do when not
 * saving). */
int fw_hw_finish(fw_hw *h, char *err, size_t errlen);

/* Closes everything fw_hw_open opened. */
void fw_hw_close(fw_hw *h);

/* ---- projector latency (calibrate-latency) ------------------------------------------------ */

typedef struct fw_latency {
    int flashes;              /* flashes measured */
    int64_t latency_us;       /* median, from the projector's report to the first camera
                                 exposure that starts in the new light */
    int64_t min_us, max_us;
    int64_t frame_period_us;  /* the camera's, median */
    int frames;               /* latency in frame periods, rounded */
    double dark_dn, bright_dn;/* mean levels seen */
} fw_latency;

/* Flashes the projector from black to white `flashes` times (0: 3) and watches the
 * camera (opened at its sensor's size by the call, started and stopped) for the first
 * frame in the new light. The camera and projector are the unwrapped ones (no sync).
 * Returns 0 or a negative code: HAL_EIO when the camera never sees the flash (the
 * projector does not light the camera's view). */
int fw_latency_measure(hal_device *dev, int flashes, fw_latency *out, char *err, size_t errlen);

#endif
