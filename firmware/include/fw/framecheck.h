/*
 * The capture's own checks, beside the decoder: what a frame or the whole sequence shows
 * about a fault before (or instead of) the decoder's per-pixel judgement. The decode sink
 * (fw/decode_sink.h) runs them on every frame it takes; fw_scan_run (fw/scan.h) asks for
 * the sequence's diagnosis and refuses with the cause's own code.
 *
 *  - A damaged frame (fw_frame_damaged): a band of at least FW_FC_BAND_ROWS rows whose
 *    samples differ from their right and their lower neighbours by more than 1/8 of the
 *    signal range on average, both ways: noise, not an image (a pattern's stripes run
 *    one way, so one of the two differences stays small even for the finest Gray bit;
 *    the camera's noise is far below it), among rows that read as an image (a frame
 *    with noise in half of its rows or more is no image at all: the decoder's judgement
 *    refuses it as not fitting the patterns). The sink refuses such a frame with
 *    FW_EDAMAGED before the decoder sees it, and the session shows the pattern again
 *    (fw/session.h). Damage that looks like an image (zeros, a stale buffer) is not
 *    found here: zeros read as shadow, and a stale buffer as a sequence error.
 *  - Out of step (fw_framecheck_step): the mean of a grid of samples per frame against
 *    each pattern's mean light (pde_pattern_value over the projector), fitted as
 *    a + b light(pattern[k - s]) for a lag s of -2..8 frames, a blank projector before
 *    the first pattern. A lag s != 0 that explains 90% of the means' variance and fits
 *    at least 4 times better than s = 0 is a projector whose image comes s frames late
 *    (a latency), or early. Frames the decoder passes over unread (the other axis) are
 *    left out of the fit.
 *  - Projector gamma (fw_framecheck_gamma): with white and black references and a phase
 *    sequence, the phase frames' mean over (white - black), on the well-lit unsaturated
 *    samples, is 1/2 for a linear projector and mean(((1 + cos)/2)^g) for a gamma g;
 *    inverted for g. Gray codes with inverses are immune to a gamma (a pair is
 *    compared); phase shifting is not (the sinusoid's harmonics move its phase).
 *  - Image motion (fw_framecheck_motion): the translation between the first
 *    pattern-free image (white + black; without references the first phase sequence's
 *    mean, times 2) and the last (the last phase sequence's mean, times 2), at half
 *    resolution: an integer search, then Lucas-Kanade. It needs white and black or a
 *    second phase sequence on the last one's axis, and a phase sequence; otherwise it is
 *    not measured.
 *  - Light that moved (fw_framecheck_dc_reject): temporal sets, the first and the last
 *    phase sequence's pattern-free images compared per pixel (below).
 * Memory: one buffer (fw_ctx slot FW_CTX_SCAN_CHECK when a context is given, else
 * malloc'd once), a 48 x 36 sample grid per frame and two half-resolution images (three
 * for a temporal set with references: white + black, the first and the last sequence).
 */
#ifndef WOUNDSCAN_FW_FRAMECHECK_H
#define WOUNDSCAN_FW_FRAMECHECK_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "fw/ctx.h"
#include "hal/hal.h"
#include "pdecore/pattern.h"

#define FW_FC_BAND_ROWS 4
#define FW_FC_GX 48
#define FW_FC_GY 36
#define FW_FC_MAX_FRAMES 64

typedef struct fw_framecheck {
    int width, height, bit_depth;
    int proj_width, proj_height;
    const pde_pattern *patterns;
    int npatterns;
    bool fed[FW_FC_MAX_FRAMES];
    double mean[FW_FC_MAX_FRAMES];   /* per frame: the sample grid's mean (DN) */
    uint16_t *samples;               /* npatterns x FW_FC_GX x FW_FC_GY */
    int hw, hh;                      /* half-resolution size */
    float *first, *last;             /* white + black (else the first phase sequence x 2 / N);
                                        the last phase sequence x 2 / N */
    float *seq0;                     /* the first phase sequence x 2 / N (a temporal set), or NULL */
    int white, black;                /* their pattern indices, -1 none */
    int nphase;                      /* frames of the last phase sequence, -1: no motion check */
    int nfirst;                      /* frames of the first phase sequence, -1: none */
    pde_pattern last_phase, first_phase;
    bool temporal;                   /* two or more phase sequences on one axis (a temporal set) */
    void *buf;
    size_t buf_bytes;
    fw_ctx *ctx;                     /* NULL: buf is malloc'd */
} fw_framecheck;

/* True when frame f holds a damaged band (see above); *row0 and *rows say where the first
 * one starts and that FW_FC_BAND_ROWS of it were seen (may be NULL). A clean frame costs
 * a quarter of its rows read and compared (and the rows above those whose differences
 * along the row are large, for the other difference): every band holds a row whose index is
 * FW_FC_BAND_ROWS - 1 modulo FW_FC_BAND_ROWS, so when no such row is noisy the frame has
 * no band; otherwise every row is judged (the same answer as judging every row). */
bool fw_frame_damaged(const hal_frame *f, int *row0, int *rows);

/* Prepares fc for a sequence of n patterns of frames width x height (fc->ctx may be set
 * before). Returns 0 or FW_ENOMEM. */
int fw_framecheck_begin(fw_framecheck *fc, const pde_pattern *patterns, int n, int width,
                        int height, int bit_depth, int proj_width, int proj_height);

/* Records frame k (after it was accepted). */
void fw_framecheck_add(fw_framecheck *fc, const hal_frame *f, int k);

/* The sequence's lag in frames: 0 in step, s != 0 when the frames show pattern k - s
 * (a projector latency of s frames). Needs every frame recorded; 0 otherwise. */
int fw_framecheck_step(const fw_framecheck *fc);

/* The projector's gamma as the frames show it (1 linear). Returns 0, or -1 when the set
 * or the light cannot tell (no references or no phase, too few well-lit samples). */
int fw_framecheck_gamma(const fw_framecheck *fc, double *gamma);

/* The image's translation from the first to the last pattern-free image, camera px.
 * Returns 0, or -1 when not measured (see above). */
int fw_framecheck_motion(const fw_framecheck *fc, double *dx, double *dy);


/* Temporal sets (two or more phase sequences on one axis, no Gray code): per pixel, the
 * first and the last phase sequence's pattern-free images (2 / N times their sums, at half
 * resolution) are two estimates of the same light taken at different times. Where the
 * texture moved under the pixel between them they disagree beyond the noise: such a
 * valid pixel's phase was bent by the motion too (3 steps have no residual to show it),
 * so it becomes INCONSISTENT (x invalid). The limit: FW_FC_DC_SIGMA sigma of the
 * difference (noise_dn per frame) plus FW_FC_DC_REL of the pixel's light; pixels near
 * saturation are not compared. Fills *rejected and *compared (the valid pixels compared;
 * either may be NULL). Returns 0, or -1 when the set has no such pair (nothing changed). */
#define FW_FC_DC_SIGMA 4.0
#define FW_FC_DC_REL 0.2
int fw_framecheck_dc_reject(const fw_framecheck *fc, double noise_dn, int32_t *x_q16,
                            uint8_t *status, uint32_t *rejected, uint32_t *compared);

void fw_framecheck_free(fw_framecheck *fc);

#endif
