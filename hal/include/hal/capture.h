/*
 * Recorded captures (docs/capture-format.md, version 1): read, validate and write a
 * capture directory, and replay it through the HAL as a camera.
 *
 * A capture in memory is a hal_capture: the manifest's content, with frame pixels
 * loaded on demand. The reader accepts any capture that follows the spec, whoever
 * wrote it, and refuses a bad one with a message that names the file and the key
 * ("capture.json: calibration.camera.fx: must be finite and > 0").
 *
 * Memory: hal_capture_read fills a caller-owned hal_capture and allocates the outline
 * and margin arrays inside it; hal_capture_free releases them. Host (Linux) only.
 */
#ifndef WOUNDSCAN_HAL_CAPTURE_H
#define WOUNDSCAN_HAL_CAPTURE_H

#include <stddef.h>
#include <stdint.h>
#include <stdbool.h>

#include "hal/hal.h"
#include "pdecore/camera.h"
#include "pdecore/pattern.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HAL_CAPTURE_MAX_FRAMES 256
#define HAL_CAPTURE_PATH_MAX 256

typedef struct hal_capture_frame {
    char file[HAL_CAPTURE_PATH_MAX]; /* relative to the capture directory */
    pde_pattern pattern;
    double exposure_us;              /* < 0 when absent */
    double gain;                     /* < 0 when absent */
    double t_us;                     /* < 0 when absent */
} hal_capture_frame;

/* The truth metrics of docs/measurements.md; NaN where a capture does not give one. */
typedef struct hal_truth_metrics {
    double area_mm2, projected_area_mm2, bed_area_mm2;
    double volume_mm3, raised_volume_mm3;
    double max_depth_mm, mean_depth_mm;
    double perimeter_mm, length_mm, width_mm;
} hal_truth_metrics;

typedef struct hal_capture {
    char dir[4096];                  /* the directory it was read from (or will be written to) */
    char captured_at[64];            /* "" when absent */
    char device_model[64], device_serial[64], device_firmware[64];

    int width, height, bit_depth, black_level;
    pde_rig rig;                     /* calibration: camera, projector, projector_from_camera */
    char calibration_id[128], calibration_date[32];

    int nframes;
    hal_capture_frame frames[HAL_CAPTURE_MAX_FRAMES];

    /* annotations and extras; has_* false when absent */
    char photo[HAL_CAPTURE_PATH_MAX];  /* "" when absent */
    bool has_body_axis;
    double body_axis[2];
    bool has_aim;
    double aim[2];
    int outline_n;                   /* 0 when absent */
    double (*outline)[2];

    /* truth (simulator only) */
    char truth_depth[HAL_CAPTURE_PATH_MAX];  /* "" when absent */
    char truth_mask[HAL_CAPTURE_PATH_MAX];
    int truth_margin_n;
    double (*truth_margin)[2];
    bool has_truth_metrics;
    hal_truth_metrics truth;
} hal_capture;

/* Sets every field to "absent" (metrics NaN, counts 0, strings ""). */
void hal_capture_init(hal_capture *cap);

/* Reads and validates dir/capture.json and checks every listed frame's header (present,
 * P5, the sensor's size, maxval = 2^bit_depth - 1 or 255 at 8 bits, not truncated).
 * Returns 0, or HAL_EFORMAT / HAL_EIO with a one-line reason in err. */
int hal_capture_read(const char *dir, hal_capture *cap, char *err, size_t errlen);

/* Loads frame k's pixels into pixels[width * height] (values as stored, 0..maxval).
 * Returns 0, or HAL_EFORMAT / HAL_EIO with the reason in err. */
int hal_capture_load_frame(const hal_capture *cap, int k, uint16_t *pixels, char *err, size_t errlen);

/* Writes cap's manifest as dir/capture.json (the directory must exist). Frames, truth
 * maps and the photo are written with the netpbm functions below. */
int hal_capture_write_manifest(const char *dir, const hal_capture *cap, char *err, size_t errlen);

/* Releases the arrays that hal_capture_read allocated; the struct may be read again. */
void hal_capture_free(hal_capture *cap);

/* ---- netpbm ------------------------------------------------------------------------ */

/* Binary PGM (P5), maxval < 256 one byte a sample, else two, most significant first. */
int hal_pgm_write(const char *path, int width, int height, int maxval, const uint16_t *pixels);
/* Reads a P5 PGM; *pixels is malloc'ed (free it). */
int hal_pgm_read(const char *path, int *width, int *height, int *maxval, uint16_t **pixels,
                 char *err, size_t errlen);
/* Colour PPM (P6), 8-bit, rgb[3 * width * height]. */
int hal_ppm_write(const char *path, int width, int height, const uint8_t *rgb);
/* PFM ("Pf", one channel, little-endian), rows given top to bottom in memory (the
 * file stores them bottom to top, as PFM defines). */
int hal_pfm_write(const char *path, int width, int height, const float *values);
int hal_pfm_read(const char *path, int *width, int *height, float **values, char *err, size_t errlen);

/* ---- replay: a capture as a HAL camera ------------------------------------------------ */

/* A camera backend that delivers the capture's frames in capture order, each frame's
 * pattern_index its index in cap->frames, then HAL_EEND. Frames are served from
 * memory loaded at start (Y16, or Y8 at bit_depth 8). The hal_replay struct is the
 * backend's context; its contents are private. */
typedef struct hal_replay {
    const hal_capture *cap;
    int next;
    int nbuffers, lent;
    uint16_t **pixels;
    bool started;
    char err[256];
} hal_replay;

extern const hal_camera_ops hal_replay_ops;

/* Wires a replay context to a capture that outlives it. */
void hal_replay_init(hal_replay *r, const hal_capture *cap);

#ifdef __cplusplus
}
#endif

#endif /* WOUNDSCAN_HAL_CAPTURE_H */
