/*
 * What sl.c (the plan and the pde_real finish) and sl_fx.c (the integer feed and finish)
 * share: the per-frame operations, the packing of the state words and the integer
 * per-pixel checks. Integer only, so sl_fx.c stays free of floating point.
 */
#ifndef PDECORE_SL_INTERNAL_H
#define PDECORE_SL_INTERNAL_H

#include "pdecore/sl.h"

/* what feeding one frame does (dec->op) */
enum {
    SL_OP_SKIP = 0,         /* axis-y pattern: passed over */
    SL_OP_REF_STORE = 1,    /* the first reference: store it (white: saturation mark) */
    SL_OP_WHITE_SECOND = 2, /* white after black: ref = W - B, mid */
    SL_OP_BLACK_SECOND = 3, /* black after white: ref = W - B, mid */
    SL_OP_PAIR_FIRST = 4,   /* first of a Gray pair: pend = v */
    SL_OP_PAIR_SECOND = 5,  /* second of a pair: bit arg from pend vs v */
    SL_OP_SINGLE = 6,       /* Gray bit arg without inverse: v vs mid */
    SL_OP_PHASE = 7         /* phase step arg */
};

/* dec->first flags */
#define SL_F_CODE 0x01u      /* this frame writes the code word first: store, not OR */
#define SL_F_C 0x02u         /* ... the phase sum C first */
#define SL_F_S 0x04u
#define SL_F_R 0x08u
#define SL_F_POS_FIRST 0x10u /* pair: the pending frame was the non-inverted pattern */
#define SL_F_WHITE 0x20u     /* REF_STORE: the frame is the white */

/* the saturation mark in ref */
#define SL_REF_SAT 0xFFFFu

/* code word layout: Gray bits at 0.., weak bits at WS.., the inconsistency flag */
#define SL_C16_WS 7
#define SL_C16_FLAG 14
#define SL_C32_WS 14
#define SL_C32_FLAG 30

/* The pattern's integer identity (the fields its kind uses). */
static inline uint32_t sl_key(const pde_pattern *p)
{
    uint32_t k = (uint32_t)p->kind & 3u;
    if (p->kind == PDE_PATTERN_GRAY) {
        k |= ((uint32_t)p->axis & 1u) << 2 | ((uint32_t)p->bit & 15u) << 3 |
             (p->inverted ? 1u : 0u) << 7;
    } else if (p->kind == PDE_PATTERN_PHASE) {
        k |= ((uint32_t)p->axis & 1u) << 2 | ((uint32_t)p->step & 127u) << 8 |
             ((uint32_t)p->steps & 127u) << 15;
    }
    return k;
}

/* A phase pattern's period bit for bit (no floating-point operation). */
static inline uint64_t sl_period_bits(const pde_pattern *p)
{
    uint64_t b = 0;
    if (p->kind == PDE_PATTERN_PHASE) {
        pde_memcpy(&b, &p->period, sizeof p->period);
    }
    return b;
}

static inline uint32_t sl_gray_to_binary(uint32_t g)
{
    g ^= g >> 1;
    g ^= g >> 2;
    g ^= g >> 4;
    g ^= g >> 8;
    return g;
}

/* floor(v / 2^s) for any sign (>> of a negative value is implementation-defined) */
static inline int64_t sl_floor_shift(int64_t v, int s)
{
    return v >= 0 ? v >> s : -((-v + ((int64_t)1 << s) - 1) >> s);
}

/* The word of pixel i: Gray bits, weak bits and flag, unpacked. */
static inline void sl_code_of(const pde_sl_decoder *d, size_t i, uint32_t *g, uint32_t *weak,
                              bool *flag)
{
    uint32_t mask = (1u << d->gray_bits) - 1u;
    if (d->code16 != NULL) {
        uint32_t w = d->code16[i];
        *g = w & mask;
        *weak = (w >> SL_C16_WS) & mask;
        *flag = ((w >> SL_C16_FLAG) & 1u) != 0u;
    } else {
        uint32_t w = d->code32[i];
        *g = w & mask;
        *weak = (w >> SL_C32_WS) & mask;
        *flag = ((w >> SL_C32_FLAG) & 1u) != 0u;
    }
}

/* The checks before any phase: saturation and shadow from the references, the Gray
 * word's consistency flag. Returns a status (PDE_SL_VALID: go on). */
static inline int sl_check_refs(const pde_sl_decoder *d, uint32_t ref, bool flag)
{
    if (ref == SL_REF_SAT) {
        return PDE_SL_SATURATED;
    }
    if (ref < (uint32_t)d->min_contrast) {
        return PDE_SL_SHADOW;
    }
    if (flag) {
        return PDE_SL_INCONSISTENT;
    }
    return PDE_SL_VALID;
}

/* The phase amplitude checks: amp_dn against min_modulation and white - black, and for
 * even N the residual. cs: |C + iS| in the sums' own scale (Q(q)), r_abs: |R|. */
static inline int sl_check_phase(const pde_sl_decoder *d, uint32_t ref, uint32_t amp_dn,
                                 uint64_t cs, uint64_t r_abs)
{
    if (amp_dn < (uint32_t)d->min_modulation) {
        return PDE_SL_SHADOW;
    }
    if (amp_dn > ref / 2u + ref / 8u + (uint32_t)d->min_contrast) {
        return PDE_SL_INCONSISTENT;
    }
    if (d->even) {
        /* |R| 2^q <= residual/256 |C + iS| + slack, slack N min_modulation / 2 in DN */
        uint64_t lhs = r_abs << (unsigned)d->q;
        uint64_t slack = ((uint64_t)(uint32_t)d->steps * (uint32_t)d->min_modulation / 2u)
                         << (unsigned)d->q;
        if (lhs > ((cs * (uint64_t)(uint32_t)d->residual_q8) >> 8) + slack) {
            return PDE_SL_INCONSISTENT;
        }
    }
    return PDE_SL_VALID;
}

/* The Gray block's centre in Q16.16: block k covers columns k 2^L .. k 2^L + 2^L - 1. */
static inline int32_t sl_block_centre_q16(const pde_sl_decoder *d, uint32_t k)
{
    return (int32_t)((k << (unsigned)(d->low_bit + 16)) +
                     ((((uint32_t)1u << (unsigned)d->low_bit) - 1u) << 15));
}

/* Gray bits against the final x (Q16.16): a weak bit must lie near its own transition
 * (the blur explains it there), else AMBIGUOUS; a confidently read bit that disagrees
 * with the column of x must lie within the strong window, else MISMATCH. Weak bits are
 * judged first: a weak bit read wrong moves the unwrapping, but flipping bit b reflects
 * the column about one of bit b's transitions, so the distance to it survives. */
static inline int sl_check_bits(const pde_sl_decoder *d, uint32_t g, uint32_t weak, int32_t x_q16)
{
    int32_t col = (int32_t)sl_floor_shift((int64_t)x_q16 + 32768, 16);
    const int32_t last = ((int32_t)1 << (d->low_bit + d->gray_bits)) - 1;
    col = col < 0 ? 0 : col > last ? last : col;
    uint32_t k = (uint32_t)col >> (unsigned)d->low_bit;
    uint32_t expect = (k ^ (k >> 1)) & ((1u << d->gray_bits) - 1u);
    uint32_t wrong = (expect ^ g) & ~weak;
    if ((wrong | weak) == 0u) {
        return PDE_SL_VALID;
    }
    for (int pass = 0; pass < 2; pass++) {
        uint32_t bits = pass == 0 ? weak : wrong;
        uint32_t lim = (uint32_t)(pass == 0 ? d->window_q16 : d->strong_window_q16);
        for (int j = 0; j < d->gray_bits; j++) {
            if (((bits >> j) & 1u) == 0u) {
                continue;
            }
            /* transitions of bit b = L + j at x = 2^b - 1/2 + m 2^(b+1) */
            unsigned b = (unsigned)(d->low_bit + j);
            uint32_t per = 1u << (b + 17u);
            uint32_t u = ((uint32_t)x_q16 + 32768u - (1u << (b + 16u))) & (per - 1u);
            uint32_t dist = u < per - u ? u : per - u;
            if (dist > lim) {
                return pass == 0 ? PDE_SL_AMBIGUOUS : PDE_SL_MISMATCH;
            }
        }
    }
    return PDE_SL_VALID;
}

/* The direction check, fed with horizontally adjacent valid pixels (x Q16.16, Gray
 * block k): the phase must advance the same way as the Gray code. A 4-step sequence
 * with steps 0 and 2 swapped is a perfect sinusoid mirrored within each half period,
 * which no per-pixel test can see; this one sees it. */
static inline void sl_dir_update(pde_sl_decoder *d, int32_t x0, uint32_t k0, int32_t x1, uint32_t k1)
{
    if (k0 == k1) {
        if (x1 != x0) {
            d->dir_in += x1 > x0 ? 1 : -1;
            d->n_in++;
        }
    } else {
        d->dir_cross += k1 > k0 ? 1 : -1;
        d->n_cross++;
    }
}

static inline void sl_counts_clear(pde_sl_decoder *d)
{
    for (int s = 0; s < PDE_SL_NSTATUS; s++) {
        d->counts[s] = 0;
    }
    d->dir_in = d->dir_cross = 0;
    d->n_in = d->n_cross = 0;
}

/* The capture-level verdict after a finish: PDE_ECORRUPT when too many lit pixels fail
 * the consistency checks or the phase runs against the Gray code, else 0. */
static inline int sl_verdict(const pde_sl_decoder *d)
{
    const uint32_t *c = d->counts;
    uint64_t lit = (uint64_t)c[PDE_SL_VALID] + c[PDE_SL_INCONSISTENT] + c[PDE_SL_AMBIGUOUS] +
                   c[PDE_SL_MISMATCH] + c[PDE_SL_OUTSIDE];
    uint64_t bad = lit - c[PDE_SL_VALID];
    if (lit >= 16u && bad * 256u > (uint64_t)(uint32_t)d->max_bad_q8 * lit) {
        return PDE_ECORRUPT;
    }
    int64_t ain = d->dir_in < 0 ? -d->dir_in : d->dir_in;
    int64_t acr = d->dir_cross < 0 ? -d->dir_cross : d->dir_cross;
    if (d->n_in >= 32u && d->n_cross >= 4u && 2 * ain >= (int64_t)d->n_in &&
        2 * acr >= (int64_t)d->n_cross && (d->dir_in < 0) != (d->dir_cross < 0)) {
        return PDE_ECORRUPT;
    }
    return 0;
}

/* x (Q16.16) inside the projector, [-1/2, W - 1/2)? */
static inline bool sl_inside(const pde_sl_decoder *d, int32_t x_q16)
{
    return x_q16 >= -32768 && (int64_t)x_q16 < ((int64_t)d->proj_width << 16) - 32768;
}

#endif /* PDECORE_SL_INTERNAL_H */
