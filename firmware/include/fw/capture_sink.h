/*
 * --save-capture: a session sink that writes every frame the decoder takes, and at the
 * end the manifest, as a capture directory (docs/capture-format.md) through the HAL's
 * writers (hal_pgm_write, hal_capture_write_manifest), so a field capture can be
 * replayed ("woundscan measure DIR" gives the same figures) and shared. And a tee that
 * hands each frame to two sinks (the decoder and the writer).
 *
 * Frames are written as frame_NNN.pgm at the frame's bit depth (8-bit formats, YUYV's
 * luma included, as maxval 255); the manifest takes the device's description (sensor
 * size, calibration and its id, outline, aim, truth metrics) with the frames' bit depth
 * and black level, the pattern of each frame and its time after frame 0. A restarted
 * sequence starts the frames again. Nothing is written outside dir, which must exist.
 */
#ifndef WOUNDSCAN_FW_CAPTURE_SINK_H
#define WOUNDSCAN_FW_CAPTURE_SINK_H

#include <stddef.h>
#include <stdint.h>

#include "fw/session.h"
#include "hal/capture.h"

typedef struct fw_capture_sink {
    char dir[4096];
    const hal_capture *meta;       /* the device's description; outlives the sink */
    /* private */
    const pde_pattern *patterns;
    int n, written, width, height, bit_depth;
    int64_t t0;
    double t_us[HAL_CAPTURE_MAX_FRAMES];
    uint16_t *scratch;
    size_t scratch_n;
    char err[512];
} fw_capture_sink;

void fw_capture_sink_init(fw_capture_sink *c, const char *dir, const hal_capture *meta);
fw_sink fw_capture_sink_ops(fw_capture_sink *c);
/* Writes the manifest of the frames written. Returns 0 or a HAL_E* code with the reason. */
int fw_capture_sink_finish(fw_capture_sink *c, char *err, size_t errlen);
void fw_capture_sink_free(fw_capture_sink *c);

typedef struct fw_tee {
    fw_sink a, b;
} fw_tee;

/* A sink that gives begin and each frame to a, then to b (the first failure stops). */
fw_sink fw_sink_tee(fw_tee *t, fw_sink a, fw_sink b);

#endif
