/*
 * One scan: the capture session through the HAL, streamed into the decoder, then
 * triangulated into an organised point grid (XYZ per camera pixel, camera mm) with a
 * per-pixel depth sigma. This is `woundscan depth` and the first half of
 * `woundscan measure`.
 *
 * The device must say what it is (hal_device.capture: sensor size and bit depth,
 * calibration; a replayed capture and the simulator do; a live camera gets it from its
 * calibration file). The pattern set is the device's when it fixes one (a recording),
 * else the standard set for skin (pdecore/pattern.h).
 */
#ifndef WOUNDSCAN_FW_SCAN_H
#define WOUNDSCAN_FW_SCAN_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "fw/ctx.h"
#include "fw/session.h"
#include "fw/status.h"
#include "hal/backend.h"
#include "pdecore/camera.h"
#include "pdecore/sl.h"

typedef struct fw_scan_opts {
    fw_session_opts session;
    bool keep_white;        /* keep the white reference frame (for reports, auto margin) */
    double noise_dn;        /* sensor noise per frame in DN for the depth sigma; 0: 3 DN at
                               10 bits, scaled with bit depth */
    const fw_sink *tee;     /* also gets every frame the decoder takes (--save-capture);
                               NULL: none */
    int threads;            /* decode on this many threads (fw_ctx_threads: the context
                               keeps its pool); 0: as the context is (a one-shot scan:
                               one). The outputs are the same for any count */
    bool depth_only;        /* only Z of the points: X, Y and sigma are NULL, neither
                               allocated nor written (a depth map's caller: `woundscan
                               depth --pfm` without --ply); not for a measurement */
    double max_motion_px;   /* image motion between the first and the last pattern-free
                               images beyond which the scan is refused as moved
                               (fw/framecheck.h); 0: FW_SCAN_MAX_MOTION_PX */
} fw_scan_opts;

/* The default of fw_scan_opts.max_motion_px (camera px), and how far from 1 a projector
 * gamma (either way, as a factor) is named as the cause of a sequence error. */
#define FW_SCAN_MAX_MOTION_PX 7.0
#define FW_SCAN_GAMMA_OFF 1.3

typedef struct fw_scan {
    int width, height, bit_depth;
    pde_rig rig;
    /* per pixel, width * height, row-major; NaN where invalid */
    pde_real *X, *Y, *Z, *sigma;
    int32_t *x_q16;          /* decoded projector column (Q16.16), PDE_SL_X_INVALID */
    uint16_t *modulation;    /* DN */
    uint8_t *status;         /* pde_sl_status */
    uint8_t *level;          /* Gray level of x (pde_sl_fx_finish_levels): 0 for phase */
    uint16_t *white;         /* the white frame's values, or NULL */
    uint32_t counts[PDE_SL_NSTATUS];
    pde_sl_verdict verdict;  /* the decoder's whole-capture judgement */
    size_t valid;            /* pixels with a point */
    size_t lit;              /* pixels that saw the projector (not rejected as shadow) */
    double valid_fraction;   /* valid / lit: how much of what was lit decoded (0 when
                                nothing was lit) */
    fw_session_stats session;
    double gamma;            /* the projector gamma the frames show (fw/framecheck.h), 0 unknown */
    double motion_px;        /* image motion over the sequence (fw/framecheck.h), -1 unknown */
    double decode_ms, triangulate_ms;  /* in-process, this scan */
    bool borrowed;           /* the arrays belong to a context (fw_scan_run_in) */
    uint32_t motion_q16;     /* the motion's signature (Q16 of the decoded image): the
                                decoder's sequence signature plus the pixels rejected
                                after it as moved: the islands of another period
                                (pdecore/sl_motion.h) and moved_px */
    bool faint_is_shadow;    /* a temporal set: the decoder's SHADOW also marks lit pixels
                                too faint for the cue to unwrap (pdecore/sl.h), so a
                                shadowed pixel is not known to be unlit (fw/measure.h,
                                "Shadows": the shadow's bound is not applied) */
    uint32_t moved_px;       /* temporal sets: decoded pixels whose first and last phase
                                sequences saw different light (the texture moved under
                                them; fw_framecheck_dc_reject), made inconsistent */
} fw_scan;

/* fw_scan_run's refusals of a capture, one code per cause (pde_sl_judge), each with a
 * one-line reason and the measured fraction in err */
#define FW_SCAN_ESYNC FW_ESYNC           /* the projector and camera out of step, or frames swapped */
#define FW_SCAN_EMOVED FW_EMOVED         /* the scanner or the patient moved during the sequence */
#define FW_SCAN_EDARK FW_EDARK           /* too little projector light */
#define FW_SCAN_EBLURRED FW_EBLURRED     /* out of focus or blurred */
#define FW_SCAN_ESATURATED FW_ESATURATED /* too bright: saturated */

/* The code of a decoder cause (PDE_SL_CAUSE_*; 0 for none or an unknown one). */
int fw_scan_cause_code(int cause);

/* One line saying why a capture failed, from its verdict: "the scanner or the patient
 * moved during the scan (31% of the well-lit image disagrees between frames)". Empty
 * when the verdict names no cause. Returns out. */
char *fw_scan_cause_text(const pde_sl_verdict *v, char *out, size_t len);

/* The rig's direction for the decoder (pde_sl_config.x_direction): the sign of the
 * projector column's change with the camera's x, at the camera centre, 150 mm out. */
int fw_scan_x_direction(const pde_rig *rig);

fw_scan_opts fw_scan_defaults(void);

/* Runs the session on dev (opening its camera at the sensor's size), decodes and
 * triangulates. Returns 0, or a negative code of fw/status.h with a one-line reason in err:
 * HAL_E* (the camera or projector failed), PDE_E* (decoding or triangulation refused),
 * FW_EDEVICE (the device does not say what it is, or its frames do not match its
 * calibration), FW_ESYNC (the frames do not fit the patterns: scan again), the causes
 * the capture's own checks find (fw/framecheck.h: FW_ESTEP, a projector out of step,
 * and also a Gray frame of single patterns shown twice, pde_sl_gray_repeat;
 * FW_EGAMMA, when the decoder refused the capture and the phase frames show a gamma off
 * by more than FW_SCAN_GAMMA_OFF; FW_EMOVED, image motion beyond max_motion_px), the
 * session's FW_ESTEP and FW_EDAMAGED (fw/session.h), FW_ENOMEM. Its private context is
 * one-shot (fw_ctx.one_shot, fw/ctx.h): the triangulator is built in the decoder's
 * workspace once the decode is done, the same points in less fresh memory. */
int fw_scan_run(hal_device *dev, const fw_scan_opts *opts, fw_scan *scan, char *err, size_t errlen);

/* fw_scan_run in a persistent context (fw/ctx.h): the per-pixel arrays, the decoder's
 * workspace and the triangulator (while the calibration is the same) are c's and are
 * reused; scan's arrays stay valid until c's next scan. */
int fw_scan_run_in(fw_ctx *c, hal_device *dev, const fw_scan_opts *opts, fw_scan *scan,
                   char *err, size_t errlen);

/* Triangulates decoded columns already in scan->x_q16 / modulation (used by fw_scan_run
 * and by the timing loop of `woundscan depth --time`). */
int fw_scan_triangulate(fw_scan *scan, const pde_sl_decoder *dec, double noise_dn, char *err,
                        size_t errlen);

/* The same with the triangulator of a context (built at its first use for this rig). */
int fw_scan_triangulate_in(fw_ctx *c, fw_scan *scan, const pde_sl_decoder *dec,
                           double noise_dn, char *err, size_t errlen);

/* Allocates the per-pixel arrays of a width x height scan; every other field of scan is
 * zeroed first (the caller fills the rig, bit depth and so on after). Returns 0 or
 * FW_ENOMEM. */
int fw_scan_alloc(fw_scan *scan, int width, int height, bool keep_white);

/* Frees the arrays the scan owns (none when they are a context's). */
void fw_scan_free(fw_scan *scan);

#endif
