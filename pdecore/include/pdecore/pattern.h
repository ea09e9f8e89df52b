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
 * The standard set (pde_pattern_standard_set) is chosen for skin; see docs/pdecore.md
 * ("The standard pattern set") for the reasons.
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

/* The index of the highest Gray bit needed to cover n projector columns or rows:
 * the smallest b with 2^(b+1) >= n. */
int pde_pattern_gray_top_bit(int n);

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_PATTERN_H */
