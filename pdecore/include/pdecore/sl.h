/*
 * Structured-light decoding: for every camera pixel, which projector column lit it (to
 * a fraction of a column), how strongly the pattern was seen there, and whether the
 * answer can be trusted, with the reason when it cannot.
 *
 * The decoder streams: frames are fed one at a time, in capture order, each with its
 * pattern, and it keeps a few bytes of integer state per pixel, never a frame. So the
 * firmware can hand every camera buffer back as soon as pde_sl_feed returns.
 *
 *   pde_sl_config cfg = {...};            sequence, sizes, bit depth (thresholds 0 = default)
 *   pde_sl_check(&cfg);  size_t n = pde_sl_workspace_size(&cfg);   refuses undecodable sequences
 *   pde_sl_decoder dec; pde_sl_init(&dec, &cfg, work, n);
 *   for each frame k: pde_sl_feed(&dec, &frame_k, &pattern_k);
 *   pde_sl_fx_finish(&dec, x_q16, modulation, status);  integer path (the fast one), or
 *   pde_sl_finish(&dec, x, modulation, status);         pde_real reference path
 * For a capture held in memory, pde_sl_fx_decode does all of it in one call, band by
 * band, with the state of a band kept in cache (same results, bit for bit).
 *
 * ---- What it decodes (axis x patterns; axis y patterns are passed over) -------------
 *  - white and black references: once each; required with a Gray code, optional for
 *    phase-only sets (without them the phase frames' peak stands in for white - black:
 *    saturation, shadow and the amplitude checks come from the phase);
 *  - Gray code, bits top..L where top = pde_pattern_gray_top_bit(proj_width) and
 *    0 <= L <= top (a Gray code that stops short of bit 0 resolves blocks of 2^L
 *    columns). Each bit either with its inverse (the pair is compared: albedo-free) or
 *    alone (thresholded against the white/black midpoint, with a margin from noise_q4);
 *    mixing is allowed;
 *  - one N-step phase sequence (3 <= N <= 64, every step once) of any period P
 *    (2 <= P < 32768, need not be an integer or a power of two);
 *  - combined: the Gray code picks the period, the phase gives the position in it. This
 *    needs 2^L <= P / 2, which is what makes the unwrapping robust: a Gray code wrong
 *    by one block next to a block boundary (where its last bit is blurred) still lies
 *    within P/2 of the truth, so the period is still right (docs/pdecore-sl.md).
 *  - Gray alone, graceful: x is the centre of the finest block the pixel's bits can be
 *    trusted at (2^L columns at best; the per-pixel level is an output of the _levels
 *    finishes, its sigma 2^level / sqrt(12) px);
 *  - phase alone when one period spans the projector (P >= proj_width);
 *  - temporal phase unwrapping: two or three x phase sequences of different periods,
 *    each N >= 3 steps, without a Gray code: a fine period with a one-period cue
 *    (P2 >= proj_width), a chain of three ending in one period, or the two- or
 *    three-frequency heterodyne (the beat P1 P2 / (P2 - P1), or the beat of the two
 *    beats, spans the projector). Each stage is unwrapped against the one before; a
 *    stage more than P/4 off its predecessor is MISMATCH, a pixel too faint for its cue
 *    to unwrap the next period (4 sigma of the stage's position, from noise_q4, within
 *    P_next / 4) is SHADOW.
 * Anything else (a Gray code without references, one reference alone, Gray bits
 * missing at the top or with gaps, Gray with two phase periods, four periods, periods
 * no cue or beat spans the projector with, a repeated pattern, 2^L > P/2, phase alone
 * with P < proj_width) is refused by pde_sl_check and pde_sl_init with
 * PDE_EUNSUP; invalid patterns with the code of pde_pattern_check.
 *
 * ---- Order (checked on the whole sequence at init, PDE_EORDER if broken) ------------
 *  - white and black (either order) come before every axis-x Gray frame;
 *  - a Gray pattern and its inverse are adjacent among the axis-x and reference frames
 *    (either one first; axis-y frames may sit between them);
 *  - everything else is free: Gray bits in any order, phase steps in any order and
 *    anywhere (before, between or after the Gray pairs), axis-y frames anywhere.
 * pde_sl_feed then requires the frames in exactly the configured order and returns
 * PDE_EORDER for a frame whose pattern is not the next one configured.
 *
 * ---- State per pixel (pde_sl_state_bytes) --------------------------------------------
 *   uint16 white-black contrast, or the phase frames' peak (or the saturation mark) 2
 *   uint16 pending first frame of a Gray pair      (if any pair)   2
 *   uint16 white/black midpoint     (if any Gray bit without inverse) 2
 *   Gray code and weak-bit mask: uint16 up to 7 bits, else uint32  2 or 4
 *   per x phase sequence, sums C, S (and R, the N/2 harmonic, for even N):
 *     int16 each when N = 4 or N = 3 and bit_depth <= 14 (exact), else int32
 *                                                                  4-6 or 8-12
 * The standard set (white, black, Gray 9..4 with inverses, 4-step phase, period 32) at
 * bit depths up to 14: 2 + 2 + 2 + 3 x 2 = 12 bytes per pixel. Two 3-step sequences
 * (fine + cue) at up to 14 bits, with or without references: 2 + 4 x 2 = 10 bytes.
 *
 * ---- Per-pixel output -------------------------------------------------------------
 *   x            projector column coordinate, projector pixels, column c spans
 *                [c - 0.5, c + 0.5) (docs/capture-format.md); fx path: int32 Q16.16,
 *                PDE_SL_X_INVALID where invalid; float path: NaN where invalid
 *   modulation   pattern amplitude in input DN: half the peak-to-peak swing of the
 *                phase sinusoid (2/N |C + iS|); Gray-only sets: (white - black) / 2
 *   status       pde_sl_status, the first check that failed
 *
 * ---- Arithmetic ----------------------------------------------------------------------
 * Input of 8 to 16 bits. Accumulation is exact integer arithmetic shared by both paths
 * (N = 4: weights 0 and +-1; other N: weights cos, sin rounded to Q(q) with q chosen so
 * that the sums fit int32, q >= 7, giving a phase error below 2^-q rad). The fx finish
 * uses an integer atan2 (octant reduction, one division, a 257-entry table, linear
 * interpolation: error <= 2^-19 turn) and Q16.16 positions; pde_sl_finish uses pde_atan2 in pde_real.
 * Where both are valid they agree within 1e-4 projector px at P = 32 (measured 5e-5;
 * 3e-6 P in general; the tests allow 2e-3 px), and they give the same status except
 * where a threshold is met to the last bit (none in the tests' captures).
 * On SSE2/NEON targets the feed (16- and 32-bit Gray words, the 4-step sums) and the
 * finish run in GCC vector extensions for a Gray code (pairs or singles, any lowest bit
 * L) with a 4- or 3-step phase of any period, for Gray alone and for the temporal sets
 * (each sequence's atan2; the stages per pixel) - every named set (pattern.h); there
 * the atan2's division is an IEEE double division, which is exact for its operands.
 * The layouts left (sums of N >= 5 steps or of deep pixels, one phase without Gray,
 * Gray with a temporal set), and every target without vectors, run the scalar code,
 * which gives the same bits (pde_sl_set_vector; test_sl_layouts.c).
 *
 * Every function returns 0 or a negative PDE_E* code.
 *
 * Stack bound: 2048 bytes for any function declared here, on Cortex-M0+ and M4F: its
 * worst call chain with a margin (`make size` lists each chain; make test checks the
 * bound, scripts/stack.py).
 */
#ifndef PDECORE_SL_H
#define PDECORE_SL_H

#include "pdecore/pde.h"
#include "pdecore/pattern.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- frames -------------------------------------------------------------------------- */

/* Pixel layouts, read in place. The values equal the HAL's hal_pixfmt, so a firmware
 * can pass a hal_frame's format through a cast. */
typedef enum pde_sl_pixfmt {
    PDE_SL_Y8 = 1,   /* one byte per pixel; bit_depth must be 8 */
    PDE_SL_Y16 = 2,  /* 16-bit little-endian, value in the low bit_depth bits (higher
                        bits are masked off) */
    PDE_SL_Y10P = 3, /* MIPI RAW10: groups of 4 pixels in 5 bytes, the 4 high bytes
                        (bits 9..2) then one byte of the low bit pairs, pixel 0 in bits
                        1..0; bit_depth 10, width a multiple of 4 */
    PDE_SL_Y12P = 4, /* MIPI RAW12: groups of 2 pixels in 3 bytes, the 2 high bytes
                        (bits 11..4) then one byte of the low nibbles, pixel 0 in bits
                        3..0; bit_depth 12, width a multiple of 2 */
    PDE_SL_YUYV = 5  /* YUV 4:2:2 Y0 U Y1 V (a colour webcam): the luma, every second
                        byte, is read in place, chroma ignored; bit_depth 8, width even */
} pde_sl_pixfmt;

/* A camera frame the decoder reads in place; the caller owns the memory, which the
 * decoder does not keep after pde_sl_feed returns. */
typedef struct pde_sl_frame {
    const uint8_t *data;   /* first byte of row 0 */
    size_t size;           /* bytes readable at data: at least
                              (height - 1) * stride + pde_sl_row_bytes(format, width) */
    int width, height;     /* pixels; must equal the decoder's */
    int stride;            /* bytes from one row to the next, >= the row's bytes */
    pde_sl_pixfmt format;
    int bit_depth;         /* must equal the decoder's bit_depth */
} pde_sl_frame;

/* Bytes of one row of width pixels (0 for an unknown format). */
size_t pde_sl_row_bytes(pde_sl_pixfmt format, int width);

/* ---- results ------------------------------------------------------------------------- */

typedef enum pde_sl_status {
    PDE_SL_VALID = 0,
    PDE_SL_SHADOW = 1,       /* white - black below min_contrast, or the phase
                                modulation below min_modulation: no usable light */
    PDE_SL_SATURATED = 2,    /* the white reference reached sat_level */
    PDE_SL_INCONSISTENT = 3, /* the frames do not fit the patterns: a Gray pair or
                                phase amplitude larger than white - black allows, or
                                (even N) a phase residual above residual_q8 */
    PDE_SL_AMBIGUOUS = 4,    /* a Gray bit too weak to read, away from its own
                                transition (where blur would explain it) */
    PDE_SL_MISMATCH = 5,     /* a confidently read Gray bit disagrees with the
                                phase-unwrapped column */
    PDE_SL_OUTSIDE = 6,      /* the decoded column lies outside the projector */
    PDE_SL_NSTATUS = 7
} pde_sl_status;

/* A short constant English name of a status ("shadow"); never NULL. */
const char *pde_sl_status_name(int status);

/* x_q16 of an invalid pixel in the fixed-point output. */
#define PDE_SL_X_INVALID INT32_MIN

/* ---- configuration ------------------------------------------------------------------- */

#define PDE_SL_MAX_FRAMES 256

typedef struct pde_sl_config {
    int width, height;            /* camera image, 1..16384 each */
    int bit_depth;                /* 8..16 */
    int proj_width, proj_height;  /* projector, for the patterns' valid ranges */
    const pde_pattern *patterns;  /* the capture's sequence in capture order; read by
                                     init only (not kept) */
    int count;                    /* 1..PDE_SL_MAX_FRAMES */

    /* Thresholds; 0 selects the default given. */
    int min_contrast;      /* DN, white - black below it is shadow; 2^(bit_depth-6) */
    int min_modulation;    /* DN, phase modulation below it is shadow; 2^(bit_depth-7) */
    int sat_level;         /* DN, a white at or above it is saturated; 2^bit_depth - 1 */
    int weak_shift;        /* a Gray bit is weak when its contrast is below
                              (white - black) >> weak_shift (pairs; half that for
                              single patterns); 1..8, default 1 (one half) */
    int window_q4;         /* 1/16 projector px: a weak bit is accepted within this
                              distance of its own transition; default 2^L / 4 px (at
                              least 1 px) with phase, 2^(L-1) px + 1/16 for Gray alone */
    int strong_window_q4;  /* 1/16 projector px: a confidently read bit that disagrees
                              with the phase is accepted within this distance of its
                              transition (hand motion between frames); default 0 */
    int residual_q8;       /* even N: |R| above residual_q8/256 of |C + iS| is
                              inconsistent (R is the N/2 harmonic, 0 for a sinusoid;
                              a 10% gamma error gives about 0.05); default 64 */
    int max_bad_q8;        /* the finish functions return PDE_ECORRUPT when more than
                              max_bad_q8/256 of the lit, unsaturated pixels carry a
                              sequence error's signature (inconsistent or mismatched);
                              default 51 (20%). Ambiguous and outside pixels never count:
                              blur and dim light are not sequence errors */
    int noise_q4;          /* 1/16 DN: the camera's noise per frame (1 sigma); default
                              3 DN at 10 bits, scaled by 2^(bit_depth - 10) above 10 bits
                              (3 DN below). It sets the single patterns' margin (a bit
                              read against the white/black midpoint is weak below
                              (white - black) / 2^(weak_shift + 3) + 2.45 sigma, two sigma of
                              the difference) and the
                              modulation a temporal cue needs to unwrap its finer
                              period (the temporal sets above) */
    int x_direction;       /* the rig's direction: +1 when projector columns increase
                              with the camera's x (projector to the camera's left... as
                              the calibration gives it), -1 when they decrease, 0 unknown.
                              When known, codes running the other way along camera rows
                              are a sequence error (a Gray bit's frames swapped mirrors
                              the columns, which no per-pixel check can see) */
    int hand_held;         /* 1: the scanner is held in a hand (pdecore/sl_motion.h): a
                              Gray frame's contrast may exceed white - black by 50%, not
                              25% (between the references and a later frame the skin's
                              texture moves under the pixel) before the pixel is
                              inconsistent; 0: a fixed rig */
} pde_sl_config;

/* ---- the decoder --------------------------------------------------------------------- */

/* One axis-x phase sequence of the decoder (private to sl.c and sl_fx.c). compact: 0
 * int32 sums C, S (and R for even N) with weights in Q(q); 4: the 4-step int16 sums
 * (C, S, R, weights 0 and +-1); 3: the 3-step int16 sums C' = 2 v0 - v1 - v2 and
 * S' = v1 - v2, from which the int32 sums of the general path follow exactly
 * (C = C' 2^(q-1), S = S' ws[1]). */
typedef struct pde_sl_seq {
    int steps, q, compact, even;
    int32_t period_q16;            /* P in Q16.16 */
    int64_t inv_period_q48;        /* 2^48 / period_q16 */
    uint32_t mod_scale_q32;        /* |C + iS| -> DN: 2^32 * 2 / (N 2^q) */
    pde_real period;
    int32_t wc[64], ws[64];        /* weights, Q(q) */
    int16_t *c16, *s16, *r16;      /* state planes (or NULL) */
    int32_t *c32, *s32, *r32;
} pde_sl_seq;

/* One step of temporal phase unwrapping: the binary angle coef[0] a0 + coef[1] a1 +
 * coef[2] a2 of the sequences' phases (a beat when two coefficients are non-zero) read
 * as a position of period period_q16; stage 0 is absolute (its period spans the
 * projector), every later stage is unwrapped against the one before. */
typedef struct pde_sl_stage {
    int8_t coef[3];
    int64_t period_q16;            /* may exceed 2^31 for a beat */
    int64_t inv_period_q48;        /* 2^48 / period_q16 (0 for stage 0) */
    uint32_t need_amp;             /* DN: the weakest sequence's modulation needed for this
                                      stage's position to unwrap the next one (0: none) */
    pde_real period;
} pde_sl_stage;

/* The decoder object. The caller owns it (a static or stack object, about 7 KiB) and
 * the workspace it points into; every field is private to sl.c and sl_fx.c. */
typedef struct pde_sl_decoder {
    int width, height, bits, proj_width, proj_height;
    int count, next;               /* frames in the sequence, index of the next one */
    int has_phase, has_gray, has_pairs, has_singles, has_refs, compact, even;
    int low_bit, gray_bits, steps, q;
    int min_contrast, min_modulation, sat_level, weak_shift, single_margin;
    int32_t window_q16, strong_window_q16, residual_q8;
    int32_t period_q16;            /* sequence 0's P in Q16.16 */
    int64_t inv_period_q48;        /* 2^48 / period_q16 */
    uint32_t mod_scale_q32;        /* phase |C + iS| -> DN: 2^32 * 2 / (N 2^q) */
    pde_real period;               /* P, for the pde_real path */
    int nseq, nstage;              /* axis-x phase sequences (finest first), stages */
    pde_sl_seq seq[3];
    pde_sl_stage stage[3];
    uint8_t op[PDE_SL_MAX_FRAMES];    /* per frame: what feeding it does */
    uint8_t arg[PDE_SL_MAX_FRAMES];   /* Gray bit index j = bit - L, or phase step */
    uint8_t sqi[PDE_SL_MAX_FRAMES];   /* phase: which sequence */
    uint8_t first[PDE_SL_MAX_FRAMES]; /* first-touch flags: store, do not accumulate */
    uint32_t key[PDE_SL_MAX_FRAMES];  /* the pattern's integer fields, for feed's check */
    uint64_t pbits[PDE_SL_MAX_FRAMES];/* a phase pattern's period, bit for bit */
    uint16_t *ref, *pend, *mid;       /* state planes, width * height each (or NULL) */
    uint16_t *code16;
    uint32_t *code32;
    int16_t *c16, *s16, *r16;         /* sequence 0's planes (copies of seq[0]'s) */
    int32_t *c32, *s32, *r32;
    int max_bad_q8, x_direction;
    uint32_t counts[PDE_SL_NSTATUS];  /* per status, filled by the finish functions */
    int64_t dir_in, dir_cross;        /* the direction check's sums (sl_internal.h) */
    uint32_t n_in, n_cross;
    uint32_t n_lowmod;                /* shadow by phase modulation, with white - black
                                         above min_contrast (blur, not darkness) */
    uint32_t n_amb_lit;               /* ambiguous (and Gray-alone fallback) pixels in
                                         the sequence signature */
    int64_t dir2;                     /* the order check (sl_internal.h) */
    uint32_t n2;
    uint32_t n_jump[2];               /* Gray alone: neighbours 3+ blocks apart, up, down */
    uint32_t n_level[16];             /* valid pixels per Gray level (Gray alone) */
    int scalar;                       /* pde_sl_set_vector(dec, false) */
    int hand_held;                    /* pde_sl_config.hand_held */
    int degenerate;                   /* a 3-step sequence's sums on one line (sl_motion.c) */
} pde_sl_decoder;

/* Checks a configuration as init does, so an undecodable sequence is refused before any
 * memory is found for it. Returns 0, PDE_EINVAL (sizes, bit depth, an invalid pattern),
 * PDE_EDOM (a non-finite period), PDE_EUNSUP (a set this decoder does not decode, see
 * the top of this file) or PDE_EORDER (a decodable set in an order it cannot stream). */
int pde_sl_check(const pde_sl_config *cfg);

/* Workspace bytes for a configuration, or 0 when pde_sl_check refuses it. */
size_t pde_sl_workspace_size(const pde_sl_config *cfg);

/* State bytes per pixel for a configuration (the figure of the header's table), or a
 * negative code as pde_sl_check. */
int pde_sl_state_bytes(const pde_sl_config *cfg);

/* Prepares dec for one sequence. work: work_bytes bytes, aligned to PDE_ALIGN, owned by
 * the caller until the decoder is no longer used; no need to clear it. Returns 0, the
 * codes of pde_sl_check, or PDE_ENOSPC when work_bytes is too small. */
int pde_sl_init(pde_sl_decoder *dec, const pde_sl_config *cfg, void *work, size_t work_bytes);

/* Starts the same sequence over (the state is overwritten by the first frames). */
void pde_sl_reset(pde_sl_decoder *dec);

/* Feeds the next frame of the sequence. pattern: what the frame shows, checked against
 * the configured next pattern (NULL: take it as that one). Integer only.
 * A frame the decoder passes over (pde_sl_reads false) is never read: frame may be NULL
 * or have NULL data (its pattern is still checked; a frame given with data is checked
 * as any other).
 * Returns 0; PDE_EORDER when the pattern is not the next configured one or the
 * sequence is complete (the state is unchanged: the caller may feed the right frame);
 * PDE_EINVAL when the frame's size, format, bit depth, stride or byte count is wrong. */
int pde_sl_feed(pde_sl_decoder *dec, const pde_sl_frame *frame, const pde_pattern *pattern);

/* Whether the feed and the integer finish may use their vector kernels (true, the
 * default after pde_sl_init, on targets that have them: SSE2, NEON) or must take the
 * scalar path, the reference the kernels match bit for bit (false;
 * tests/pdecore/test_sl_layouts.c compares the two on every named pattern set).
 * Returns 0, PDE_EINVAL for NULL. */
int pde_sl_set_vector(pde_sl_decoder *dec, bool on);

/* True when feeding frame k (0 <= k < the sequence's count) reads its samples; false for
 * the frames the decoder passes over (axis-y patterns) and for k out of range, so that
 * a caller need not load, copy or unpack them. */
bool pde_sl_reads(const pde_sl_decoder *dec, int k);

/* Feeds count frames at once (frames[k] shows patterns[k]; patterns may be NULL),
 * processing the image in bands of rows so that a band's state stays in cache: the
 * result equals count calls of pde_sl_feed (a passed-over frame's data may be NULL).
 * Every frame is checked before any is used; on error nothing is fed. */
int pde_sl_feed_all(pde_sl_decoder *dec, const pde_sl_frame *frames,
                    const pde_pattern *patterns, int count);

/* True when every frame of the sequence has been fed. */
bool pde_sl_complete(const pde_sl_decoder *dec);

/* The pde_real reference path: x (projector px, NaN where invalid), modulation (DN;
 * may be NULL) and status (may be NULL), width * height each, row-major, dense.
 * Fills dec->counts (pixels per pde_sl_status).
 * Returns 0; PDE_ECORRUPT, with every output written, when the capture carries a
 * sequence error's signature (more than max_bad_q8 of the pixels in good light
 * inconsistent, mismatched or unreadable where blur cannot explain it, or the codes
 * running the wrong way along camera rows: a frame swapped, repeated or late, the
 * projector out of step, or a part of the scene moved; pde_sl_judge says which and how
 * much). Blur, dim light and shadow never give it;
 * PDE_EORDER when the sequence is incomplete; PDE_EINVAL for a NULL x.
 * The direction check needs neighbouring camera pixels that share Gray blocks (camera
 * sampling finer than 2^L projector px, as on the device: about 0.8 px per pixel). */
int pde_sl_finish(pde_sl_decoder *dec, pde_real *x, pde_real *modulation, uint8_t *status);

/* The integer path: x_q16 (projector px in Q16.16, PDE_SL_X_INVALID where invalid),
 * modulation (DN, saturated to 65535; may be NULL), status (may be NULL). No floating
 * point. Fills dec->counts. Returns as pde_sl_finish (0, PDE_ECORRUPT with the outputs
 * written, PDE_EORDER, PDE_EINVAL). */
int pde_sl_fx_finish(pde_sl_decoder *dec, int32_t *x_q16, uint16_t *modulation, uint8_t *status);

/* The finishes with the per-pixel Gray level as one more output (may be NULL):
 * level[i] = j when x is the centre of a Gray block of 2^j projector columns (Gray-alone
 * sets: the finest level the pixel's bits can be trusted at, L at best; its projector-x
 * sigma is 2^j / sqrt(12) px), 0 where x comes from a phase (its sigma is
 * pde_sl_sigma_model's) and where the pixel is invalid. pde_tri_points_fx_levels takes
 * it. Otherwise as pde_sl_fx_finish and pde_sl_finish. */
int pde_sl_fx_finish_levels(pde_sl_decoder *dec, int32_t *x_q16, uint16_t *modulation,
                            uint8_t *status, uint8_t *level);
int pde_sl_finish_levels(pde_sl_decoder *dec, pde_real *x, pde_real *modulation, uint8_t *status,
                         uint8_t *level);

/* pde_sl_feed_all followed by pde_sl_fx_finish, band by band: the fastest way to
 * decode a capture held in memory. Same results and codes as the two calls. */
int pde_sl_fx_decode(pde_sl_decoder *dec, const pde_sl_frame *frames,
                     const pde_pattern *patterns, int count,
                     int32_t *x_q16, uint16_t *modulation, uint8_t *status);

/* ---- bands: one capture on several cores ---------------------------------------------- */

/* A band's tallies: what a finish counts over its rows (private to sl_fx.c; merged by
 * pde_sl_band_merge into the decoder's counts and checks). */
typedef struct pde_sl_tally {
    uint32_t counts[PDE_SL_NSTATUS];
    int64_t dir_in, dir_cross;
    uint32_t n_in, n_cross;
    uint32_t n_lowmod, n_amb_lit;
    int64_t dir2;                  /* the order check's sums */
    uint32_t n2;
    uint32_t n_jump[2];            /* neighbours 3+ blocks apart, up and down */
    uint32_t n_level[16];
} pde_sl_tally;

/* Rows y0..y1-1 of a capture, fed and finished on their own: every check of the decoder
 * looks along rows only, so bands are independent and one merge of their tallies gives
 * the whole capture's counts and verdict, the same as one decoder's (bit for bit: x,
 * modulation, status, counts, verdict; tests/pdecore/test_sl_layouts.c). The caller
 * owns it; the fields are private to sl_fx.c. */
typedef struct pde_sl_band {
    int index, nbands, y0, y1;
    int next;                      /* frames fed to this band since the decoder's next */
    int finished;
    pde_sl_tally tally;
} pde_sl_band;

/* Band index of nbands (1 <= nbands <= height): rows index * height / nbands up to
 * (index + 1) * height / nbands. Returns 0, PDE_EINVAL for NULL arguments or indices out
 * of range.
 *
 * The band functions read the decoder without changing it and write only their band's
 * rows of its state and of the outputs, so different bands of one decoder may run at
 * the same time on different threads (pdecore itself starts none); pde_sl_band_merge
 * then runs alone. Usage, from a reset (or fresh) decoder, for each frame k in order:
 * pde_sl_band_feed on every band (any thread; the frame's buffer is free once every
 * band has returned); then pde_sl_band_fx_finish on every band; then one
 * pde_sl_band_merge. */
int pde_sl_band_init(const pde_sl_decoder *dec, int index, int nbands, pde_sl_band *band);

/* Feeds the band's rows of the next frame of the band (the decoder's next frame plus the
 * frames this band has taken). Checks and returns as pde_sl_feed (a passed-over frame
 * may come without samples); on error the band is unchanged. */
int pde_sl_band_feed(const pde_sl_decoder *dec, pde_sl_band *band, const pde_sl_frame *frame,
                     const pde_pattern *pattern);

/* The integer finish of the band's rows into the whole-image arrays x_q16, modulation,
 * status, level (each dense width * height; modulation, status and level may be NULL),
 * its tallies kept in the band. Returns 0; PDE_EORDER when the band has not taken every
 * frame; PDE_EINVAL for a NULL x_q16. */
int pde_sl_band_fx_finish(const pde_sl_decoder *dec, pde_sl_band *band, int32_t *x_q16,
                          uint16_t *modulation, uint8_t *status, uint8_t *level);

/* Merges nbands finished bands that tile the image (band i of nbands, in order) into the
 * decoder: its counts and checks as one finish of the whole capture would leave them,
 * its sequence complete. Returns as pde_sl_fx_finish (0, or PDE_ECORRUPT when the capture
 * carries a sequence error's signature; pde_sl_judge then says why); PDE_EINVAL when the
 * bands do not tile the image or one is not finished. */
int pde_sl_band_merge(pde_sl_decoder *dec, const pde_sl_band *bands, int nbands);

/* ---- the whole capture's verdict ----------------------------------------------------- */

/* Why a capture cannot be measured, or what it lost most. */
typedef enum pde_sl_cause {
    PDE_SL_CAUSE_NONE = 0,        /* decodable: enough of the image decoded */
    PDE_SL_CAUSE_OUT_OF_SYNC = 1, /* a sequence error: the projector and camera out of step,
                                     a frame swapped, repeated or late (the signatures
                                     cover most of the lit image, or the phase runs
                                     against the Gray code) */
    PDE_SL_CAUSE_MOVED = 2,       /* the frames disagree in part of the image only: the
                                     scanner or the patient moved during the sequence */
    PDE_SL_CAUSE_DARK = 3,        /* too dark: white - black below min_contrast */
    PDE_SL_CAUSE_BLURRED = 4,     /* out of focus or blurred: the patterns' finest detail
                                     unreadable (ambiguous Gray bits, phase modulation
                                     below min_modulation where white - black is fine) */
    PDE_SL_CAUSE_SATURATED = 5,   /* the white reference (or a phase frame) saturated */
    PDE_SL_CAUSE_TOO_LITTLE = 6,  /* too little of the wound seen (the firmware's
                                     judgement on the wound's own pixels; the decoder
                                     never gives it) */
    PDE_SL_NCAUSE = 7
} pde_sl_cause;

/* A short constant English name of a cause ("out of sync"); never NULL. */
const char *pde_sl_cause_name(int cause);

/* The whole-capture judgement of the last finish. Fractions in Q16 (65536 = all):
 *   sequence_q16   inconsistent + mismatched over the pixels with adequate contrast
 *                  (lit, unsaturated: not shadow, not saturated), the signature of a
 *                  sequence error (blur and dim light give ambiguous or shadow pixels,
 *                  which never count)
 *   dark_q16       shadow by white - black (below min_contrast) over all pixels
 *   saturated_q16  saturated over all pixels
 *   blurred_q16    ambiguous, plus shadow by phase modulation where white - black is
 *                  fine, over the pixels with adequate contrast
 *   valid_q16      valid over all pixels
 * cause and fraction_q16: OUT_OF_SYNC or MOVED with sequence_q16 when the finish
 * refused the capture (PDE_ECORRUPT): OUT_OF_SYNC when the phase runs against the Gray
 * code or the signature covers at least half of the adequate pixels, MOVED when it
 * covers part of them (more than max_bad_q8, less than half). Otherwise, when valid_q16
 * is below min_valid_q16 (0: the default, 1/2), the largest loss of DARK, SATURATED and
 * BLURRED with its fraction; else NONE with valid_q16. levels[j]: valid pixels decoded
 * at Gray level j (Gray-alone sets; sl.h's per-pixel level). */
typedef struct pde_sl_verdict {
    int cause;                /* pde_sl_cause */
    uint32_t fraction_q16;
    uint32_t sequence_q16, dark_q16, saturated_q16, blurred_q16, valid_q16;
    uint32_t levels[16];
} pde_sl_verdict;

/* Fills *v from the last finish (pde_sl_finish, pde_sl_fx_finish or pde_sl_fx_decode
 * and their _levels forms). Returns 0; PDE_EINVAL for NULL arguments or min_valid_q16
 * outside 0..65536; PDE_EORDER when no finish has run. Integer only. */
int pde_sl_judge(const pde_sl_decoder *dec, int min_valid_q16, pde_sl_verdict *v);

/* The projector-x noise of a valid pixel, in projector px, for an input noise of
 * noise_dn (DN, per frame): P / (2 pi) sqrt(2 / N) noise_dn / modulation for phase
 * sets, 2^L / sqrt(12) for Gray alone. Written as sigma_x = k / modulation + floor:
 * fills *k (px DN) and *floor_px. For pde_tri_points. */
void pde_sl_sigma_model(const pde_sl_decoder *dec, pde_real noise_dn, pde_real *k,
                        pde_real *floor_px);

/* The integer atan2 of the fx path, public for its test: the angle of (x, y) as a
 * binary angle (2^32 = one turn, counter-clockwise from +x), and when amp is not
 * NULL the magnitude sqrt(x^2 + y^2) (within 0.4% + 1). |x|, |y| < 2^30.
 * Error <= 2^-19 turn (measured by tests/pdecore/test_sl_fx.c) where |(x, y)| >= 2^10,
 * below that within 1/|(x, y)| turn (the inputs' own resolution); atan2(0, 0) = 0. */
uint32_t pde_sl_fx_atan2(int32_t y, int32_t x, uint32_t *amp);

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_SL_H */
