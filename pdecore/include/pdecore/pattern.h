/*
 * Structured-light pattern sets, described once, so that the device's projector, the
 * simulator and the decoder agree on every pixel (docs/capture-format.md, "frames and
 * patterns"). Patterns are defined in linear light: 0 = projector dark, 1 = full.
 *
 *   white   1
 *   black   0
 *   gray    1 when bit `bit` of g(c) = c XOR (c >> 1) is 1, else 0; swapped if inverted
 *   phase   0.5 + 0.5 cos(2 pi (c + 0.5) / P - 2 pi k / N)
 * where c is the projector column (axis x) or row (axis y).
 *
 * The standard set (pde_pattern_standard_set) is chosen for skin (docs/pdecore-sl.md,
 * "The standard set", has the measurements):
 *  - Skin scatters light under its surface: a point-spread sigma of 0.2-0.5 mm
 *    (docs/design.md), 1.6-4 projector pixels at 150 mm where one pixel is 0.125 mm. A
 *    Gaussian keeps exp(-2 pi^2 sigma^2 / L^2) of a sinusoid of period L: 0.95-0.73 at
 *    32 px (4 mm), but 0.82-0.29 at 16 px and 0.45-0.007 at 8 px. So the sub-pixel
 *    position comes from a phase of period 32, and the Gray code stops at bit 4 (bit b
 *    has stripes 2^(b+1) px wide: bit 3's 16-px stripes would be blurred over much of
 *    their width, bit 2's and below would be gone).
 *  - Gray bits 9..4 resolve blocks of 2^4 = 16 columns = P/2. Next to a block boundary
 *    the blur makes the last bit uncertain, but either reading is a block whose centre
 *    lies within P/2 of the truth, so the period index from "nearest period to the
 *    block centre" is still right: the unwrapping is robust exactly at the boundaries.
 *    Stopping at bit 5 (blocks of P) would leave no margin; going on to bit 3 costs two
 *    frames for a bit that is unreadable next to every one of its many edges.
 *  - Every Gray pattern comes with its inverse: the bit is the sign of the pair's
 *    difference, independent of albedo (a dark wound bed next to bright skin).
 *  - 4 phase steps: an N-step phase picks up harmonic h of the projected profile when
 *    h = +-1 mod N. A gamma error is mostly a 2nd harmonic, which N = 3 aliases into the
 *    phase and N = 4 rejects; the 4-step N/2 residual then measures it (the decoder's
 *    gamma check).
 *  - Fewer frames mean less hand motion: white, black, 6 pairs, 4 steps = 18 frames for
 *    a 1024-column projector, 0.3 s at 60 Hz. The measured alternatives (P = 16: 20
 *    frames and 15% of pixels lost at sigma 4 px; P = 64: 16 frames but twice the
 *    noise; N = 3: 17 frames but 4x the error under a 10% gamma error) are worse.
 *
 * Stack bound: 256 bytes for any function declared here, on Cortex-M0+ and M4F: its
 * worst call chain with a margin (`make size` lists each chain; make test checks the
 * bound, scripts/stack.py).
 */
#ifndef PDECORE_PATTERN_H
#define PDECORE_PATTERN_H

#include "pdecore/pde.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum pde_pattern_kind {
    PDE_PATTERN_WHITE = 0,
    PDE_PATTERN_BLACK = 1,
    PDE_PATTERN_GRAY = 2,
    PDE_PATTERN_PHASE = 3
} pde_pattern_kind;

typedef enum pde_axis {
    PDE_AXIS_X = 0, /* varies along projector columns */
    PDE_AXIS_Y = 1  /* varies along projector rows */
} pde_axis;

typedef struct pde_pattern {
    pde_pattern_kind kind;
    pde_axis axis;      /* gray and phase */
    int bit;            /* gray: 0 = least significant, 0 <= bit < 16 */
    bool inverted;      /* gray */
    pde_real period;    /* phase: P in projector pixels, > 0, need not be an integer */
    int steps;          /* phase: N, 3..64 */
    int step;           /* phase: k, 0..N-1 */
} pde_pattern;

/* Checks one pattern against a projector of width x height: the capture format's
 * valid ranges (gray: 2^bit < width for axis x, < height for axis y).
 * Returns 0, PDE_EINVAL or PDE_EDOM (a non-finite period). */
int pde_pattern_check(const pde_pattern *p, int proj_width, int proj_height);

/* The pattern's linear-light value at projector coordinate c (column for axis x, row
 * for axis y; ignored for white and black), in [0, 1]. */
pde_real pde_pattern_value(const pde_pattern *p, int c);

/* One projector row y of the pattern, width samples, linear light, into out[width].
 * Returns 0 or PDE_EINVAL. */
int pde_pattern_row(const pde_pattern *p, int proj_width, int proj_height, int y, pde_real *out);

/* The same row gamma-encoded for an 8-bit projector: out = round(255 * v^(1/gamma)),
 * gamma > 0 (2.2 for a typical display). Returns 0 or PDE_EINVAL. */
int pde_pattern_row_u8(const pde_pattern *p, int proj_width, int proj_height, int y,
                       pde_real gamma, uint8_t *out);

/* The standard set for skin on a projector proj_width columns wide:
 *   white, black,
 *   gray axis x, bits from the top bit down to PDE_STD_GRAY_LOW_BIT, each followed by
 *     its inverse,
 *   phase axis x, period PDE_STD_PERIOD, PDE_STD_STEPS steps.
 * Writes up to cap patterns to out and the count to *count (always, so a call with
 * cap = 0 asks for the count). Returns 0, PDE_ENOSPC when cap is too small, or
 * PDE_EINVAL when the projector is narrower than 2 periods. */
#define PDE_STD_PERIOD 32
#define PDE_STD_STEPS 4
#define PDE_STD_GRAY_LOW_BIT 4
int pde_pattern_standard_set(int proj_width, pde_pattern *out, int cap, int *count);

/* Named pattern sets, so that projector, simulator and decoder build the same list from
 * one word. Every set is for a projector proj_width x proj_height; W below is proj_width,
 * "top" is pde_pattern_gray_top_bit(W) (9 for 1024 columns, 10 for 1824).
 *   standard      pde_pattern_standard_set (18 frames at 1024 columns)
 *   gray-full     white, black, Gray bits top..0 each followed by its inverse (22)
 *   real-gray     white, black, Gray bits top..1, no inverses (12 at 1824 columns): the
 *                 layout of a common public structured-light capture
 *   opencv46      white, black, Gray x pairs bits 9..0, a 4-step phase x of period 16,
 *                 Gray y pairs bits 9..0 (46; needs W and proj_height above 512)
 *   fine-cue      3-step phase of period W/16, then a 3-step phase of period W (one
 *                 period over the projector: the cue for temporal unwrapping); no
 *                 references (6)
 *   fine-cue4     the same with 4 steps each (8)
 *   wb-fine-cue   white, black, then fine-cue (8)
 *   wb-fine-cue4  white, black, then fine-cue4 (10)
 *   tri-freq      3-step phases of periods W/16, 5W/64 and 25W/256 (64, 80 and 100 px at
 *                 1024 columns: a three-frequency heterodyne whose beats, 320 and 400 px,
 *                 beat at 1600 px, beyond the projector; the ratios 5, 5 and 4 keep each
 *                 unwrapping step modest) (9)
 *   short-gray    white, black, Gray bits top..5 without inverses, 3-step phase of
 *                 period 64 (10 at 1024 columns)
 * The sets of at most 10 frames are the short candidates for hand-held use
 * (docs/results.md, "Short sequences"). Writes up to cap patterns to out and the count
 * to *count (a query: out NULL and cap 0 returns 0). Returns 0, PDE_ENOSPC when cap is
 * too small, PDE_EINVAL for an unknown name (then *count = 0), a NULL count, or a
 * projector too small for the set. The name is compared byte by byte (no string.h). */
int pde_pattern_named_set(const char *name, int proj_width, int proj_height, pde_pattern *out,
                          int cap, int *count);

/* The number of named sets, and the name of set i (0 <= i < count; NULL outside), in the
 * order of the list above. */
int pde_pattern_named_set_count(void);
const char *pde_pattern_named_set_name(int i);

/* The index of the highest Gray bit needed to cover n projector columns or rows:
 * the smallest b with 2^(b+1) >= n. */
int pde_pattern_gray_top_bit(int n);

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_PATTERN_H */
