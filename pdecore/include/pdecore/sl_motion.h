/*
 * Hand motion in structured-light decoding (issue 10, item 6): two passes around
 * pde_sl's finish that keep a capture measurable when the scanner moved a little during
 * the sequence, and keep it from giving wrong numbers when it moved a lot; and one check
 * of the fed state for a sequence fault no pixel shows (a Gray frame shown twice).
 *
 *   feed every frame (pde_sl_feed) ...
 *   pde_sl_gray_repeat(&dec, NULL, 0, &rep);     single Gray patterns: a frame shown twice?
 *   pde_sl_motion_compensate(&dec, work, pde_sl_motion_workspace_size(&dec), &ms);
 *   pde_sl_fx_finish_levels(&dec, x_q16, modulation, status, level);
 *   pde_sl_islands(w, h, x_q16, status, jump_q16, min_px, work2, bytes2, &rejected);
 *
 * ---- Before the finish: the even-step residual explained by motion ------------------
 * Hand motion shifts the pattern on the skin between frames: step k of an N-step phase
 * is seen at phase theta_k + delta_k instead of theta_k. To first order in delta the
 * step offsets' differences leave the phase atan2(S, C) alone (only the offsets' means
 * over the even and the odd steps enter it) but put a residual into the N/2 harmonic,
 *     R = sum_k (-1)^k v_k ~ -B sum_k (-1)^k delta_k sin(phi + theta_k) = a C + b S,
 * linear in the pixel's own C and S with two coefficients that depend only on the
 * motion. A projector's gamma error gives R ~ cos 2 phi instead, which has no linear
 * part in (C, S). So R is fitted as a C + b S by least squares over each tile of
 * `tile` x `tile` pixels (pixels with adequate contrast and modulation, a second pass
 * without the outliers of the first), and a C + b S is subtracted from every pixel's R
 * of the tile: the residual check of the finish then sees the gamma error and the
 * sequence faults it was made for, not the motion. A tile whose fit is poor (fewer than
 * 64 pixels) or whose coefficients exceed `max_coef_q12` (default 0.6: step offsets
 * differing by 1.2 rad, about 6 projector px of motion between two frames at P = 32) is
 * left as it is: a repeated or swapped frame gives a coefficient of 1 or more and stays
 * inconsistent. Only even-step sequences have R; 3-step sequences are untouched.
 * This changes the decoder's state in place (the R planes); call it once, between the
 * last feed and the finish.
 *
 * ---- After the finish: islands of another period ------------------------------------
 * Under motion a wrong period or Gray block (a temporal cue, a Gray bit seen across a
 * moving edge) moves single pixels and small patches by whole periods: a few pixels tens
 * of millimetres off are enough to make a volume wrong by orders of magnitude. On a
 * surface the decoded column changes by about one projector px per camera px. So the
 * valid pixels are joined into 4-connected regions where neighbours differ by less than
 * jump_q16 (Q16.16 projector px), and every region smaller than min_px pixels that
 * touches a valid pixel across such a jump is rejected (status PDE_SL_MISMATCH, x
 * PDE_SL_X_INVALID), and so is one below min_px / 4 with only invalid pixels round it;
 * a region of min_px / 4 or more ringed by invalid pixels is kept: nothing says it is
 * wrong (a fragmented but correct decode on a bowl's wall). *rejected counts them and
 * *regions the regions kept; the caller judges a large rejected fraction as motion.
 *
 * All three allocate nothing and keep no state; the islands and the repeat check are
 * integer only, the compensation solves each tile's 2 x 2 least squares in pde_real (double or float).
 *
 * Stack bound: 512 bytes for any function declared here, on Cortex-M0+ and M4F (`make
 * size` lists each chain; make test checks the bound, scripts/stack.py).
 */
#ifndef PDECORE_SL_MOTION_H
#define PDECORE_SL_MOTION_H

#include "pdecore/sl.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct pde_sl_motion_config {
    int tile;           /* tile side in camera px, 8..256; 0: 32 */
    int max_coef_q12;   /* |a|, |b| above it (Q12) leave a tile alone; 0: 2458 (0.6) */
} pde_sl_motion_config;

typedef struct pde_sl_motion_stats {
    uint32_t tiles;       /* tiles with an even-step phase fitted (all sequences) */
    uint32_t corrected;   /* of them, corrected */
    uint32_t refused;     /* left alone: coefficients beyond max_coef_q12 */
    int32_t max_coef_q12; /* the largest |a| or |b| of the corrected tiles */
} pde_sl_motion_stats;

/* Workspace bytes for pde_sl_motion_compensate on dec with cfg (NULL: defaults): one
 * row of tiles' sums. 0 when dec is not initialised or cfg is invalid. */
size_t pde_sl_motion_workspace_size(const pde_sl_decoder *dec, const pde_sl_motion_config *cfg);

/* Subtracts the motion's part from every even-step sequence's residual plane (above).
 * dec: every frame fed, not finished yet. cfg may be NULL (defaults); stats may be NULL.
 * Returns 0 (also when the decoder has no even-step sequence: nothing to do),
 * PDE_EINVAL (NULL dec or work, an invalid cfg), PDE_EORDER (frames still to feed) or
 * PDE_ENOSPC (work_bytes below pde_sl_motion_workspace_size). */
int pde_sl_motion_compensate(pde_sl_decoder *dec, const pde_sl_motion_config *cfg, void *work,
                             size_t work_bytes, pde_sl_motion_stats *stats);

/* The same for a decoder fed in bands (pde_sl_band_feed, sl.h): every band has been fed
 * every frame and none is finished yet; then the bands' finishes and the merge as usual.
 * The result is the same, bit for bit, as one decoder's pde_sl_motion_compensate (the
 * tiles do not follow the bands). Returns as pde_sl_motion_compensate, and PDE_EINVAL
 * for bands that are not nbands consecutive bands of dec or one already finished,
 * PDE_EORDER for a band with frames still to feed. Runs alone (no band on another
 * thread meanwhile). */
int pde_sl_band_motion_compensate(pde_sl_decoder *dec, const pde_sl_band *bands, int nbands,
                                  const pde_sl_motion_config *cfg, void *work, size_t work_bytes,
                                  pde_sl_motion_stats *stats);

/* Workspace bytes for pde_sl_islands on a width x height image (a queue of 4 bytes per
 * pixel); 0 for sizes outside 1..16384. */
size_t pde_sl_islands_workspace_size(int width, int height);

/* Rejects the valid regions smaller than min_px (above). x_q16 and status: a finish's
 * outputs, width * height each; the status array's high bit is used as a mark during the
 * call (statuses are below 128) and cleared. rejected, regions may be NULL. Returns 0,
 * PDE_EINVAL (NULL arrays, sizes, jump_q16 < 1, min_px < 1) or PDE_ENOSPC. */
int pde_sl_islands(int width, int height, int32_t *x_q16, uint8_t *status, int32_t jump_q16,
                   int min_px, void *work, size_t work_bytes, uint32_t *rejected,
                   uint32_t *regions);

/* ---- A repeated Gray frame (single patterns) ------------------------------------------
 * A Gray code of single patterns (no inverses: the real-like Gray-only set, short-gray)
 * has no pair to compare, so the projector a frame behind through its Gray frames (frame
 * m shows pattern m - 1) or ahead (the last pattern shown twice) shifts the code by one
 * bit: a valid code of a projector half or twice as wide, which no pixel can question.
 * But two frames then show the same pattern, and two adjacent bits of one Gray code never
 * read alike over an image: the finer changes half-way between the coarser's
 * transitions, so where the coarser takes both values they differ on a good part of the
 * view (half of it when the view spans many stripes). So for every two consecutive single
 * Gray frames of adjacent bits (axis-y frames between them passed over), over the pixels
 * with adequate white - black contrast where neither bit is weak: when the earlier bit
 * takes each value on at least a tenth of at least 256 such pixels and the two differ on
 * fewer than 1/64 of them, the later frame is a repeat: out->frame is its index (the
 * projector out of step from there), with the pixels compared and those differing.
 * A slip at the first Gray frame (it shows the black reference) leaves no repeat of two
 * Gray frames and stays out of reach (docs/pdecore-sl.md).
 * dec: every frame fed (on the decoder, or with bands != NULL on its nbands bands, none
 * finished); reads the decoder's state, changes nothing, before or after the finish.
 * Returns 0 (out->frame -1: no repeat, or no such pair in the set), PDE_EINVAL (NULL
 * dec or out, bands that are not the decoder's in order or one finished) or PDE_EORDER
 * (frames still to feed). */
typedef struct pde_sl_repeat {
    int frame;           /* the repeating frame's index, -1 none */
    uint32_t pixels;     /* pixels compared for that pair */
    uint32_t differ;     /* of them, reading the two bits differently */
} pde_sl_repeat;

int pde_sl_gray_repeat(const pde_sl_decoder *dec, const pde_sl_band *bands, int nbands,
                       pde_sl_repeat *out);

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_SL_MOTION_H */
