/*
 * Recorded captures (docs/capture-format.md, version 1): read, validate and write a
 * capture directory, and replay it through the HAL as a camera.
 *
 * A capture in memory is a hal_capture: the manifest's content, with frame pixels
 * loaded on demand. The reader accepts any capture that follows the spec, whoever
 * wrote it, and refuses a bad one with a one-line message that names the file and the
 * key ("capture.json: calibration.camera.fx: -3 must be > 0",
 * "frame_003.pgm (frames[3].file): truncated: 1000 of 2048000 sample bytes").
 * docs/capture-format.md ("What this implementation accepts") lists the reader's
 * choices where the spec leaves room.
 *
 * Memory: hal_capture is large (about 84 KiB: 256 frame entries); keep it static or on
 * the heap. hal_capture_read fills a caller-owned hal_capture and allocates the outline
 * and margin arrays inside it; hal_capture_free releases them with free(). A writer
 * that fills those two pointers itself either gives them malloc'ed memory or does not
 * call hal_capture_free. Host (Linux) only; every function is re-entrant.
 *
 * Errors: functions return 0, or a negative HAL_E* code: HAL_EFORMAT for content that
 * breaks the spec, HAL_EIO for a file that cannot be opened, read or written,
 * HAL_EINVAL for a bad argument, HAL_ENOMEM. Where a function takes err/errlen it
 * writes the reason there (err may be NULL).
 */
#ifndef WOUNDSCAN_HAL_CAPTURE_H
#define WOUNDSCAN_HAL_CAPTURE_H

#include <stddef.h>
#include <stdint.h>
#include <stdbool.h>

#include "hal/hal.h"
#include "pdecore/camera.h"
#include "pdecore/pattern.h"
#include "pdecore/wound.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HAL_CAPTURE_MAX_FRAMES 256   /* the spec's limit on frames[] */
#define HAL_CAPTURE_PATH_MAX 256     /* bytes of a file name in the manifest, with its NUL */
#define HAL_CAPTURE_MANIFEST "capture.json"
#define HAL_CAPTURE_MAX_POLYGON 1000000 /* vertices of outline_px / margin_px (reader limit) */

typedef struct hal_capture_frame {
    char file[HAL_CAPTURE_PATH_MAX]; /* relative to the capture directory */
    pde_pattern pattern;             /* checked with the spec's ranges against the projector */
    double exposure_us;              /* < 0 when absent */
    double gain;                     /* < 0 when absent (1 = unity) */
    double t_us;                     /* < 0 when absent; start of exposure after frame 0's */
} hal_capture_frame;

/* The truth metrics of docs/measurements.md: pdecore's metrics struct (pdecore/wound.h),
 * NaN where a capture does not give one (the writer omits NaN metrics; the reader maps
 * an absent key or null to NaN). A capture holds the PDE_METRIC_GEOMETRIC figures a
 * surface defines; the ruler figures stay NaN. */
typedef pde_metrics hal_truth_metrics;

typedef struct hal_capture {
    char dir[4096];                  /* the directory it was read from (set by the reader;
                                        used by hal_capture_load_* and hal_capture_resolve) */
    char captured_at[64];            /* "" when absent; not interpreted */
    /* device block; "" when absent (the block is written when any is non-empty) */
    char device_model[128], device_serial[128], device_firmware[128];

    /* sensor: width, height 1..16384, bit_depth 8..16, 0 <= black_level < 2^bit_depth */
    int width, height, bit_depth, black_level;
    /* calibration. rig.camera.width/height are the sensor's (the reader sets them from
     * `sensor`; the writer ignores them and writes `sensor`). */
    pde_rig rig;
    char calibration_id[128], calibration_date[32]; /* "" when absent */

    int nframes;                     /* 1..HAL_CAPTURE_MAX_FRAMES */
    hal_capture_frame frames[HAL_CAPTURE_MAX_FRAMES];

    /* annotations and extras; has_* false when absent */
    char photo[HAL_CAPTURE_PATH_MAX];  /* "" when absent; P6 file, any size */
    bool has_body_axis;
    double body_axis[2];             /* unit vector (|v| within 1e-3 of 1), towards the head */
    bool has_aim;
    double aim[2];                   /* image coordinates */
    int outline_n;                   /* 0 when absent, else >= 3 */
    double (*outline)[2];            /* outline_n vertices, closing vertex not repeated */

    /* truth (simulator only) */
    char truth_depth[HAL_CAPTURE_PATH_MAX];  /* "" when absent; Pf, sensor size */
    char truth_mask[HAL_CAPTURE_PATH_MAX];   /* "" when absent; 8-bit P5, sensor size */
    int truth_margin_n;                      /* 0 when absent, else >= 3 */
    double (*truth_margin)[2];
    bool has_truth_metrics;                  /* a `metrics` object was given */
    hal_truth_metrics truth;
} hal_capture;

/* Sets every field to "absent" (metrics NaN, counts 0, strings "", pointers NULL,
 * exposure/gain/t_us of every frame -1, black_level 0). */
void hal_capture_init(hal_capture *cap);

/* Reads and validates dir/capture.json and checks every listed file's header: each
 * frame present, a regular file inside dir (no "..", absolute path or symbolic link
 * leading out), listed once, P5, the sensor's size, maxval 255 at bit_depth 8 else
 * 2^bit_depth - 1, not truncated; the photo (P6), truth depth (Pf, sensor size) and
 * truth mask (P5, maxval 255, sensor size) likewise when listed. Pixel values are
 * checked when loaded. Never crashes or hangs on any input (FIFOs and devices are
 * refused, the manifest is limited to 16 MiB).
 * Returns 0, or HAL_EFORMAT / HAL_EIO / HAL_ENOMEM with a one-line reason in err; on
 * failure cap holds no allocations (hal_capture_free is harmless). */
int hal_capture_read(const char *dir, hal_capture *cap, char *err, size_t errlen);

/* Checks an in-memory capture against the spec's table of valid ranges (what the
 * reader checks of the manifest, without touching files). The writer calls it. */
int hal_capture_validate(const hal_capture *cap, char *err, size_t errlen);

/* The path of a file named in the manifest, dir/name, after the reader's checks: not
 * absolute, no ".." leaving the directory, and (when the file exists) its real path
 * inside the directory's real path. Writes at most outlen bytes to out.
 * Returns 0, HAL_EFORMAT (a path leaving the directory), HAL_EIO (missing) or
 * HAL_EINVAL (out too small). */
int hal_capture_resolve(const hal_capture *cap, const char *name, char *out, size_t outlen,
                        char *err, size_t errlen);

/* Loads frame k's pixels into pixels[width * height] (row-major, values as stored,
 * 0..maxval). Re-checks the header and refuses a sample above maxval.
 * Returns 0, or HAL_EINVAL (k out of range) / HAL_EFORMAT / HAL_EIO with the reason. */
int hal_capture_load_frame(const hal_capture *cap, int k, uint16_t *pixels, char *err, size_t errlen);

/* Loads truth.depth_map into depth[width * height], top row first: millimetres, NaN
 * where the ray hits nothing. Refuses infinite or non-positive depths.
 * HAL_EINVAL when the capture has no depth map. */
int hal_capture_load_truth_depth(const hal_capture *cap, float *depth, char *err, size_t errlen);

/* Loads truth.wound_mask into mask[width * height] (0 or 255; other values refused). */
int hal_capture_load_truth_mask(const hal_capture *cap, uint8_t *mask, char *err, size_t errlen);

/* Writes cap's manifest as dir/capture.json (the directory must exist), atomically
 * (a temporary file renamed over it). Validates cap first (hal_capture_validate), so it
 * never writes what the reader refuses; it does not look for the frame files, which
 * may be written before or after. Numbers are written so that they read back exactly.
 * Absent fields (per hal_capture_init) are omitted. */
int hal_capture_write_manifest(const char *dir, const hal_capture *cap, char *err, size_t errlen);

/* Reads a calibration file: one JSON object holding a capture manifest's `sensor` and
 * `calibration` blocks (docs/capture-format.md), calibration.id required, and optionally
 * "projector_latency_us" (what `woundscan calibrate-latency` measured; *latency_us NaN
 * when absent; latency_us may be NULL). Fills cap's sensor, rig and calibration id and
 * date (no frames). Messages name the file and key. Returns 0, HAL_EIO, HAL_EFORMAT. */
int hal_calibration_read(const char *path, hal_capture *cap, double *latency_us, char *err,
                         size_t errlen);

/* Sets "projector_latency_us" in a calibration file that hal_calibration_read accepts,
 * keeping every other key, by writing a new file renamed over the old one. */
int hal_calibration_set_latency(const char *path, double latency_us, char *err, size_t errlen);

/* Releases the arrays that hal_capture_read allocated (outline, truth_margin) and sets
 * their counts to 0; the struct may be read again. */
void hal_capture_free(hal_capture *cap);

/* The manifest's name of a pattern kind ("white", "black", "gray", "phase"), or NULL. */
const char *hal_pattern_kind_name(pde_pattern_kind kind);

/* A pattern list file: a JSON array of 1..cap pattern objects in capture order, each
 * exactly as a frame's "pattern" in capture.json (this page's table), e.g.
 * [{"kind": "white"}, {"kind": "phase", "axis": "x", "period": 64, "steps": 3, "step": 0}].
 * Writes them to out[0..*count). The ranges against a projector are the caller's
 * (pde_pattern_check). Returns 0, or HAL_EIO / HAL_EFORMAT with a one-line reason naming
 * the file and the entry. */
int hal_patterns_read(const char *path, pde_pattern *out, int cap, int *count, char *err,
                      size_t errlen);

/* ---- netpbm ------------------------------------------------------------------------ *
 * Our own PGM (P5), PPM (P6) and PFM ("Pf") I/O, as Netpbm and the PFM definition
 * describe them. Header tokens are separated by white space (space, tab, CR, LF, VT,
 * FF); in P5/P6 headers a comment runs from '#' to the end of its line and counts as
 * white space (as libnetpbm reads it). Exactly one white-space byte ends the header.
 * Files that are FIFOs or devices are refused, so a read never blocks. Bytes after the
 * raster are ignored (Netpbm allows further images in one file). Readers refuse
 * width or height outside 1..65535 and images over 2^28 pixels. Messages start with the
 * path. Writers return 0 or HAL_EIO/HAL_EINVAL. */

/* A netpbm file's header, as hal_pnm_probe reads it. */
typedef struct hal_pnm_info {
    char type;             /* '5' (P5), '6' (P6) or 'f' (Pf) */
    int width, height;
    int maxval;            /* P5/P6: 1..65535; Pf: 0 */
    double scale;          /* Pf: the scale (negative: little-endian); else 0 */
    size_t header_bytes;   /* offset of the raster */
    size_t raster_bytes;   /* bytes the raster needs */
    uint64_t file_bytes;   /* the file's size; the reader refuses one short of
                              header_bytes + raster_bytes as truncated */
} hal_pnm_info;

/* Reads only the header of a P5, P6 or Pf file (and the file's size).
 * Returns 0, HAL_EFORMAT (not one of those, a bad header, truncated) or HAL_EIO. */
int hal_pnm_probe(const char *path, hal_pnm_info *info, char *err, size_t errlen);

/* Binary PGM (P5), maxval 1..65535: one byte a sample when maxval < 256, else two, most
 * significant first. Samples above maxval: HAL_EINVAL, nothing written. */
int hal_pgm_write(const char *path, int width, int height, int maxval, const uint16_t *pixels);
/* Reads a P5 PGM; *pixels is malloc'ed (free it). Refuses samples above maxval. */
int hal_pgm_read(const char *path, int *width, int *height, int *maxval, uint16_t **pixels,
                 char *err, size_t errlen);
/* Colour PPM (P6), 8-bit (maxval 255), rgb[3 * width * height]. */
int hal_ppm_write(const char *path, int width, int height, const uint8_t *rgb);
/* Reads a P6 PPM of any maxval; *rgb (3 samples a pixel) is malloc'ed (free it). */
int hal_ppm_read(const char *path, int *width, int *height, int *maxval, uint16_t **rgb,
                 char *err, size_t errlen);
/* PFM ("Pf", one channel), written little-endian (scale -1), rows given top to bottom
 * in memory (the file stores them bottom to top, as PFM defines). NaN and infinities
 * are written as they are. */
int hal_pfm_write(const char *path, int width, int height, const float *values);
/* The same from doubles, each rounded to float a row at a time (no image-sized copy);
 * NaN and infinities are written as NaN. */
int hal_pfm_write_double(const char *path, int width, int height, const double *values);
/* Reads a "Pf" file of either byte order (scale < 0 little-endian, > 0 big-endian; a
 * zero or non-finite scale is refused); *values, top row first, is malloc'ed. Values
 * are returned as stored (the scale's magnitude is not applied). */
int hal_pfm_read(const char *path, int *width, int *height, float **values, char *err, size_t errlen);

/* ---- replay: a capture as a HAL camera ------------------------------------------------ *
 * A camera backend that delivers the capture's frames in capture order, frame k with
 * pattern_index k, sequence k, timestamp_us its t_us (k * 33333 when absent),
 * black_level and bit_depth of the sensor, then HAL_EEND.
 *
 * open: the capture's size at its bit depth; the format requested in want->format is
 *   granted when it can hold the data (Y8 at bit depth 8, Y16 always, Y10P at 10, Y12P
 *   at 12), else Y8 at bit depth 8 and Y16 otherwise; *want is updated.
 * set_exposure: accepted and recorded (exposure_us, gain), frames are not changed.
 * start(n): n buffers (1..32) of one frame each; (re)starts at frame 0.
 * dequeue: loads the next frame's file into a free buffer; HAL_ESTATE when all n are
 *   lent (requeue one first), HAL_EEND after the last frame, HAL_EFORMAT/HAL_EIO when a
 *   file went bad since hal_capture_read (reason in err; that frame is skipped and the
 *   next dequeue goes on with the following one). The timeout is not used.
 * set_unread(true): the following frames are lent without their samples (data NULL,
 *   size 0), their files not opened: a one-shot run of a capture whose other axis the
 *   decoder passes over reads only the frames it decodes.
 * requeue: HAL_EINVAL for a buffer that is not lent.
 * stop: releases the buffers (lent frames become invalid); close: everything.
 * Operations out of order return HAL_ESTATE. */
#define HAL_REPLAY_MAX_BUFFERS 32

typedef struct hal_replay {
    /* private: the backend's state */
    const hal_capture *cap;
    int next;                /* index of the next frame to deliver */
    int nbuffers, lent;
    bool opened, started;
    hal_pixfmt format;
    int stride;
    size_t frame_bytes;
    uint8_t *buf[HAL_REPLAY_MAX_BUFFERS];
    bool busy[HAL_REPLAY_MAX_BUFFERS];
    uint16_t *scratch;       /* one frame of samples as loaded */
    uint32_t exposure_us;    /* last set_exposure */
    float gain;
    char err[256];           /* the reason of the last failure */
    bool unread;             /* set_unread: frames are lent without loading their file */
} hal_replay;

extern const hal_camera_ops hal_replay_ops;

/* Wires a replay context to a capture that outlives it (read or filled; cap->dir must
 * name its directory). */
void hal_replay_init(hal_replay *r, const hal_capture *cap);

/* Packs one row of samples (each < 2^bit_depth) into a frame format: Y8 (samples
 * < 256), Y16 little-endian, Y10P (samples < 1024), Y12P (< 4096) or YUYV (luma < 256,
 * chroma 128; an odd width's last pair padded), as hal_frame_pixel
 * reads them; a final partial group is padded with zeros. Writes hal_row_bytes(format,
 * width) bytes. Returns 0 or HAL_EINVAL. */
int hal_pack_row(hal_pixfmt format, const uint16_t *samples, int width, uint8_t *out);

#ifdef __cplusplus
}
#endif

#endif /* WOUNDSCAN_HAL_CAPTURE_H */
