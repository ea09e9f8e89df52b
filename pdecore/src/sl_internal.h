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
#define SL_F_PEAK 0x40u      /* phase without references: ref = max(ref, v) */
#define SL_F_PEAK_FIRST 0x80u /* ... the first such frame: ref = v */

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

/* What the finish reads of the decoder, copied into a local object by each finish so
 * that the compiler can keep it in registers (the status outputs are bytes, which could
 * alias any field of the decoder). */
typedef struct sl_fin {
    const uint16_t *ref, *code16;
    const uint32_t *code32;
    const int16_t *c16, *s16, *r16;
    const int32_t *c32, *s32, *r32;
    bool has_gray, has_phase, compact, even;
    int low_bit, gray_bits, steps, q, proj_width;
    uint32_t gmask, min_contrast, min_modulation, residual_q8;
    uint32_t window_q16, strong_window_q16, mod_scale_q32;
    int32_t period_q16;
    int64_t inv_period_q48;
    int nseq, nstage;               /* temporal unwrapping when nstage > 1 */
    const pde_sl_seq *seq;
    const pde_sl_stage *stage;
} sl_fin;

static inline sl_fin sl_fin_of(const pde_sl_decoder *d)
{
    sl_fin f;
    f.ref = d->ref;
    f.code16 = d->code16;
    f.code32 = d->code32;
    f.c16 = d->c16;
    f.s16 = d->s16;
    f.r16 = d->r16;
    f.c32 = d->c32;
    f.s32 = d->s32;
    f.r32 = d->r32;
    f.has_gray = d->has_gray != 0;
    f.has_phase = d->has_phase != 0;
    f.compact = d->compact != 0;
    f.even = d->even != 0;
    f.low_bit = d->low_bit;
    f.gray_bits = d->gray_bits;
    f.steps = d->steps;
    f.q = d->q;
    f.proj_width = d->proj_width;
    f.gmask = (1u << d->gray_bits) - 1u;
    f.min_contrast = (uint32_t)d->min_contrast;
    f.min_modulation = (uint32_t)d->min_modulation;
    f.residual_q8 = (uint32_t)d->residual_q8;
    f.window_q16 = (uint32_t)d->window_q16;
    f.strong_window_q16 = (uint32_t)d->strong_window_q16;
    f.mod_scale_q32 = d->mod_scale_q32;
    f.period_q16 = d->period_q16;
    f.inv_period_q48 = d->inv_period_q48;
    f.nseq = d->nseq;
    f.nstage = d->nstage;
    f.seq = d->seq;
    f.stage = d->stage;
    return f;
}

/* A finish's counts and direction sums, kept locally and added to the decoder after. */
/* a band's tallies (sl.h's pde_sl_tally) */
typedef pde_sl_tally sl_tally;

static inline void sl_tally_clear(sl_tally *t)
{
    pde_memset(t, 0, sizeof *t);
}

static inline void sl_tally_add(pde_sl_decoder *d, const sl_tally *t)
{
    for (int s = 0; s < PDE_SL_NSTATUS; s++) {
        d->counts[s] += t->counts[s];
    }
    d->dir_in += t->dir_in;
    d->dir_cross += t->dir_cross;
    d->n_in += t->n_in;
    d->n_cross += t->n_cross;
    d->n_lowmod += t->n_lowmod;
    d->n_amb_lit += t->n_amb_lit;
    d->dir2 += t->dir2;
    d->n2 += t->n2;
    d->n_jump[0] += t->n_jump[0];
    d->n_jump[1] += t->n_jump[1];
    for (int j = 0; j < 16; j++) {
        d->n_level[j] += t->n_level[j];
    }
}

static inline void sl_counts_clear(pde_sl_decoder *d)
{
    for (int s = 0; s < PDE_SL_NSTATUS; s++) {
        d->counts[s] = 0;
    }
    d->dir_in = d->dir_cross = 0;
    d->n_in = d->n_cross = 0;
    d->n_lowmod = 0;
    d->n_amb_lit = 0;
    d->n_jump[0] = d->n_jump[1] = 0;
    d->dir2 = 0;
    d->n2 = 0;
    for (int j = 0; j < 16; j++) {
        d->n_level[j] = 0;
    }
}

/* The word of pixel i: Gray bits, weak bits and flag, unpacked. */
static inline void sl_code_of(const sl_fin *f, size_t i, uint32_t *g, uint32_t *weak, bool *flag)
{
    uint32_t w, ws, fl;
    if (f->code16 != NULL) {
        w = f->code16[i];
        ws = SL_C16_WS;
        fl = SL_C16_FLAG;
    } else {
        w = f->code32[i];
        ws = SL_C32_WS;
        fl = SL_C32_FLAG;
    }
    *g = w & f->gmask;
    *weak = (w >> ws) & f->gmask;
    *flag = ((w >> fl) & 1u) != 0u;
}

/* The checks before any phase: saturation and shadow from the references, the Gray
 * word's consistency flag. Returns a status (PDE_SL_VALID: go on). */
static inline int sl_check_refs(const sl_fin *f, uint32_t ref, bool flag)
{
    if (ref == SL_REF_SAT) {
        return PDE_SL_SATURATED;
    }
    if (ref < f->min_contrast) {
        return PDE_SL_SHADOW;
    }
    return flag ? PDE_SL_INCONSISTENT : PDE_SL_VALID;
}

/* The phase amplitude checks: amp_dn against min_modulation and white - black, and for
 * even N the residual. cs: |C + iS| in the sums' own scale (Q(q)), r_abs: |R|. */
static inline int sl_check_amp(const sl_fin *f, bool even, int q, int steps, uint32_t ref,
                               uint32_t amp_dn, uint64_t cs, uint64_t r_abs)
{
    if (amp_dn < f->min_modulation) {
        return PDE_SL_SHADOW;
    }
    if (amp_dn > ref / 2u + ref / 8u + f->min_contrast) {
        return PDE_SL_INCONSISTENT;
    }
    if (even) {
        /* |R| 2^q <= residual/256 |C + iS| + slack, slack N min_modulation / 2 in DN */
        uint64_t lhs = r_abs << (unsigned)q;
        uint64_t slack = ((uint64_t)(uint32_t)steps * f->min_modulation / 2u) << (unsigned)q;
        if (lhs > ((cs * f->residual_q8) >> 8) + slack) {
            return PDE_SL_INCONSISTENT;
        }
    }
    return PDE_SL_VALID;
}

/* sl_check_amp for the (first) phase sequence */
static inline int sl_check_phase(const sl_fin *f, uint32_t ref, uint32_t amp_dn, uint64_t cs,
                                 uint64_t r_abs)
{
    return sl_check_amp(f, f->even, f->q, f->steps, ref, amp_dn, cs, r_abs);
}

/* sl_check_amp for sequence sq of a temporal set */
static inline int sl_check_phase_seq(const sl_fin *f, const pde_sl_seq *sq, uint32_t ref,
                                     uint32_t amp_dn, uint64_t cs, uint64_t r_abs)
{
    return sl_check_amp(f, sq->even != 0, sq->q, sq->steps, ref, amp_dn, cs, r_abs);
}

/* Gray alone, graceful: the finest level j (0 .. gray_bits - 1) at which every weak bit
 * at or above j lies within window 2^j of its own transition, seen from the centre of
 * the level-j block (2^(L+j) columns); the bits below j are dropped. Writes that centre
 * (Q16.16) and *level = L + j; AMBIGUOUS when no level qualifies. At j = 0 this is
 * sl_check_bits of the block centre (a confidently read bit cannot disagree with the
 * centre of its own block). */
static inline int sl_gray_level(const sl_fin *f, uint32_t g, uint32_t weak, int32_t *x_q16,
                                int *level)
{
    const uint32_t k = sl_gray_to_binary(g);
    for (int j = 0; j < f->gray_bits; j++) {
        const unsigned lb = (unsigned)(f->low_bit + j);
        const uint32_t x = ((k >> j) << (lb + 16u)) + (((1u << lb) - 1u) << 15);
        const uint32_t lim = (uint32_t)f->window_q16 << j;
        const uint32_t bits = weak >> j << j;
        /* above the finest level, the finest kept bit must be read confidently: its
         * weakness was what the finer level could not explain by blur */
        bool ok = j == 0 || ((weak >> j) & 1u) == 0u;
        for (int b = j; b < f->gray_bits && ok; b++) {
            if (((bits >> b) & 1u) == 0u) {
                continue;
            }
            /* transitions of bit c = L + b at x = 2^c - 1/2 + m 2^(c+1) */
            const unsigned c = (unsigned)(f->low_bit + b);
            const uint32_t per = 1u << (c + 17u);
            const uint32_t u = (x + 32768u - (1u << (c + 16u))) & (per - 1u);
            const uint32_t dist = u < per - u ? u : per - u;
            ok = dist <= lim;
        }
        if (ok) {
            *x_q16 = (int32_t)x;
            *level = (int)lb;
            return PDE_SL_VALID;
        }
    }
    return PDE_SL_AMBIGUOUS;
}

/* The Gray block's centre in Q16.16: block k covers columns k 2^L .. k 2^L + 2^L - 1. */
static inline int32_t sl_block_centre_q16(const sl_fin *f, uint32_t k)
{
    return (int32_t)((k << (unsigned)(f->low_bit + 16)) +
                     ((((uint32_t)1u << (unsigned)f->low_bit) - 1u) << 15));
}

/* Gray bits against the final x (Q16.16): a weak bit must lie near its own transition
 * (the blur explains it there), else AMBIGUOUS; a confidently read bit that disagrees
 * with the column of x must lie within the strong window, else MISMATCH. Weak bits are
 * judged first: a weak bit read wrong moves the unwrapping, but flipping bit b reflects
 * the column about one of bit b's transitions, so the distance to it survives. */
static inline int sl_check_bits(const sl_fin *f, uint32_t g, uint32_t weak, int32_t x_q16)
{
    int32_t col = (int32_t)sl_floor_shift((int64_t)x_q16 + 32768, 16);
    const int32_t last = ((int32_t)1 << (f->low_bit + f->gray_bits)) - 1;
    col = col < 0 ? 0 : col > last ? last : col;
    uint32_t k = (uint32_t)col >> (unsigned)f->low_bit;
    uint32_t expect = (k ^ (k >> 1)) & f->gmask;
    uint32_t wrong = (expect ^ g) & ~weak;
    if ((wrong | weak) == 0u) {
        return PDE_SL_VALID;
    }
    for (int pass = 0; pass < 2; pass++) {
        uint32_t bits = pass == 0 ? weak : wrong;
        uint32_t lim = pass == 0 ? f->window_q16 : f->strong_window_q16;
        for (int j = 0; j < f->gray_bits; j++) {
            if (((bits >> j) & 1u) == 0u) {
                continue;
            }
            /* transitions of bit b = L + j at x = 2^b - 1/2 + m 2^(b+1) */
            unsigned b = (unsigned)(f->low_bit + j);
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
static inline void sl_dir_update(sl_tally *t, int32_t x0, uint32_t k0, int32_t x1, uint32_t k1)
{
    if (k0 == k1) {
        if (x1 != x0) {
            t->dir_in += x1 > x0 ? 1 : -1;
            t->n_in++;
        }
    } else {
        t->dir_cross += k1 > k0 ? 1 : -1;
        t->n_cross++;
    }
}

/* The order check of Gray-alone and temporal sets (never the Gray + phase layout, so
 * that the vector finish need not feed it): horizontally adjacent valid pixels in good
 * light (white - black >= 4 min_contrast) whose blocks differ (Gray alone: blocks at the
 * pixels' common level; temporal: the fine period's index), the sign of each step and
 * the jumps of 3+ blocks each way. */
typedef struct sl_order {
    bool prev;
    int level;
    uint32_t k;
} sl_order;

static inline void sl_order_update(const sl_fin *f, sl_tally *t, sl_order *o, size_t i, bool valid,
                                   int level, uint32_t k)
{
    uint32_t ref = f->ref[i];
    bool ok = valid && ref != SL_REF_SAT && ref >= 4u * f->min_contrast;
    if (ok && o->prev && level == o->level && k != o->k) {
        t->dir2 += k > o->k ? 1 : -1;
        t->n2++;
        t->n_jump[0] += k >= o->k + 3u;
        t->n_jump[1] += o->k >= k + 3u;
    }
    o->prev = ok;
    o->level = level;
    o->k = k;
}

/* The sequence error's signature after a finish: the lit, unsaturated pixels that fail
 * the consistency checks (inconsistent or mismatched; ambiguous and outside pixels are
 * blur and edges, not sequence errors), and whether the phase runs against the Gray
 * code. */
static inline uint64_t sl_adequate(const uint32_t *c)
{
    return (uint64_t)c[PDE_SL_VALID] + c[PDE_SL_INCONSISTENT] + c[PDE_SL_AMBIGUOUS] +
           c[PDE_SL_MISMATCH] + c[PDE_SL_OUTSIDE];
}

/* A fine 3-step sequence whose sums (C', S') lie on one line through the origin over
 * the image: two of its frames showed the same pattern (a repeated frame), which no
 * pixel's three values can show (sl_motion.c). */
bool pde_sl__degenerate(const pde_sl_decoder *d);

static inline bool sl_reversed(const pde_sl_decoder *d)
{
    if (d->degenerate) {
        return true;
    }
    int64_t ain = d->dir_in < 0 ? -d->dir_in : d->dir_in;
    int64_t acr = d->dir_cross < 0 ? -d->dir_cross : d->dir_cross;
    if (d->n_in >= 32u && d->n_cross >= 4u && 2 * ain >= (int64_t)d->n_in &&
        2 * acr >= (int64_t)d->n_cross && (d->dir_in < 0) != (d->dir_cross < 0)) {
        return true; /* the phase runs against the Gray code (or the cue) */
    }
    if (!d->has_phase || d->nstage > 1) {
        /* Gray alone and temporal sets (sl_order_update): the codes must advance along
         * camera rows. A Gray bit's frames out of place reflect the columns within the
         * bit's period, which runs them backwards as often as forwards; with the rig's
         * direction known, more than one step in eight the wrong way (a clean capture
         * steps back only where a bit is misread next to its transition, or at an
         * occlusion); for Gray alone, jumps of 3+ blocks both ways (a misread bit moves a
         * pixel by a block or two, a surface's steps jump one way): one in 32 steps, or
         * (a top bit's period spans the image) one per four rows */
        const int64_t a2 = d->dir2 < 0 ? -d->dir2 : d->dir2;
        if (d->n2 >= 32u && 4 * a2 < (int64_t)d->n2) {
            return true;
        }
        if (d->x_direction != 0 && d->n2 >= 32u) {
            int64_t fwd = d->x_direction > 0 ? d->dir2 : -d->dir2;
            if (8 * ((int64_t)d->n2 - fwd) > 2 * (int64_t)d->n2) {
                return true;
            }
        }
        uint32_t jmin = d->n_jump[0] < d->n_jump[1] ? d->n_jump[0] : d->n_jump[1];
        if (!d->has_phase && d->n2 >= 32u && jmin >= 4u &&
            (32u * (uint64_t)jmin > d->n2 || 4u * (uint64_t)jmin >= (uint64_t)d->height)) {
            return true;
        }
    } else if (d->x_direction != 0 && !d->has_gray && d->n_in >= 32u && 2 * ain >= (int64_t)d->n_in &&
               (d->dir_in < 0) != (d->x_direction < 0)) {
        return true; /* phase alone running against the rig */
    }
    return false;
}

/* An ambiguous pixel i (phase modulation amp_dn) is part of the signature where
 * white - black is at least 4 min_contrast and, with a phase, the phase is sharp
 * (modulation at least a quarter of white - black: a blur wide enough to weaken a Gray
 * bit beyond the window round its transition would have flattened the phase too). A
 * pair of frames showing the same pattern, or a reference out of place, leaves bits
 * weak anywhere. Gray alone falls back to coarser levels under blur, so that an
 * ambiguous pixel there is one no level explains. */
static inline bool sl_amb_counts(const sl_fin *f, size_t i, uint32_t amp_dn)
{
    uint32_t ref = f->ref[i];
    if (ref == SL_REF_SAT || ref < 4u * f->min_contrast) {
        return false;
    }
    return !f->has_phase || 4u * amp_dn >= ref;
}

/* Gray alone: a valid pixel i decoded at a coarser level than the finest, in good
 * light, where a bit below that level was read confidently under a weak one: blur
 * weakens the finest bits first (the dropped bits' weak mask 0..m), so what made a
 * coarser bit unreadable there was not blur but the frames of a bit out of place.
 * Part of the signature. */
static inline bool sl_fallback_counts(const sl_fin *f, size_t i, int level)
{
    uint32_t ref = f->ref[i], g, weak;
    bool flag;
    if (level == f->low_bit || ref == SL_REF_SAT || ref < 4u * f->min_contrast) {
        return false;
    }
    sl_code_of(f, i, &g, &weak, &flag);
    uint32_t m = weak & ((1u << (unsigned)(level - f->low_bit)) - 1u);
    return m == 0u || (m & (m + 1u)) != 0u;
}

/* PDE_ECORRUPT when the capture carries a sequence error's signature, else 0. */
static inline int sl_verdict(const pde_sl_decoder *d)
{
    const uint32_t *c = d->counts;
    uint64_t lit = sl_adequate(c);
    uint64_t bad = (uint64_t)c[PDE_SL_INCONSISTENT] + c[PDE_SL_MISMATCH] + d->n_amb_lit;
    if (lit >= 16u && bad * 256u > (uint64_t)(uint32_t)d->max_bad_q8 * lit) {
        return PDE_ECORRUPT;
    }
    return sl_reversed(d) ? PDE_ECORRUPT : 0;
}

/* x (Q16.16) inside the projector, [-1/2, W - 1/2)? */
static inline bool sl_inside(const sl_fin *f, int32_t x_q16)
{
    return x_q16 >= -32768 && (int64_t)x_q16 < ((int64_t)f->proj_width << 16) - 32768;
}

#endif /* PDECORE_SL_INTERNAL_H */
