/*
 * Structured-light decoder, integer path: the streaming feed (frames read in place, a
 * few bytes of state per pixel) and the fixed-point finish (table atan2, Q16.16
 * positions). No floating point, except that where a vector layout's finish runs in
 * vectors (SSE2/NEON only; fx_std) the atan2's one division is an IEEE double division, exact
 * for its operands (see fx_block_std_k). The Cortex-M0+ object is checked for
 * soft-float calls by `make check-symbols`.
 *
 * The feed works on blocks of SL_BLK pixels of one row, reading Y8 and Y16 rows in place
 * and unpacking a packed row's block into a small array, in loops of a constant trip
 * count with restrict pointers, 16-bit arithmetic where the ranges allow and no
 * multiplications, so that the compiler vectorises them (8 pixels per SSE2/NEON op).
 */
#include "pdecore/sl.h"
#include "sl_internal.h"
#include "sl_tables.h"

#define SL_BLK 64
/* On SIMD targets the block kernels are inlined where the trip count is the constant
 * SL_BLK, so that the compiler vectorises them; elsewhere they stay small. */
#if defined(__x86_64__) || defined(__aarch64__) || defined(__ARM_NEON)
#define SL_INLINE static inline __attribute__((always_inline))
#else
#define SL_INLINE static inline
#endif
/* The state planes, the frame and the block buffers never overlap (restrict says so,
 * but is lost on some inlined paths); tell the vectoriser not to check. */
#if defined(__GNUC__) && !defined(__clang__)
#define SL_IVDEP _Pragma("GCC ivdep")
#else
#define SL_IVDEP
#endif
/* Where the compiler has 128-bit integer vectors, the two hottest kernels (Gray
 * comparison, 4-step phase) run on full blocks in GCC's vector extensions, 8 pixels of
 * 16 bits per operation; the scalar loops below do the same arithmetic for block tails
 * and everywhere else (the tests decode images whose width mixes both). */
#if !defined(SL_NO_SIMD) && (defined(__SSE2__) || defined(__ARM_NEON)) && defined(__BYTE_ORDER__) && \
    __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
#define SL_SIMD 1
typedef int16_t sl_v8 __attribute__((vector_size(16)));
typedef uint8_t sl_b8 __attribute__((vector_size(8)));
#else
#define SL_SIMD 0
#endif
/* feed_all / fx_decode: rows per band so that a band's state is about this size */
#ifndef SL_BAND_BYTES
#define SL_BAND_BYTES (160u * 1024u)
#endif

/* ---- integer atan2 ---------------------------------------------------------------- */

static inline uint32_t fx_atan2(int32_t y, int32_t x, uint32_t *amp)
{
    /* branch-free: the quadrant of a phase is as random as it gets */
    const uint32_t mx = 0u - (uint32_t)(x < 0), my = 0u - (uint32_t)(y < 0);
    const uint32_t ax = ((uint32_t)x ^ mx) - mx, ay = ((uint32_t)y ^ my) - my;
    bool swap = ay > ax;
    uint32_t hi = swap ? ay : ax, lo = swap ? ax : ay;
    if (hi == 0u) {
        *amp = 0u;
        return 0u;
    }
    /* lo / hi in Q16, 0..65536, rounded: a 32-bit division for the 16-bit sums, a 64-bit
     * one for larger (int32) sums */
    uint32_t t = hi < 65536u ? ((lo << 16) + hi / 2u) / hi
                             : (uint32_t)((((uint64_t)lo << 16) + hi / 2u) / hi);
    uint32_t idx = t >> 8, f = t & 255u;
    uint32_t a = sl_atan_tab[idx];
    if (idx < 256u) {
        a += ((sl_atan_tab[idx + 1u] - a) * f + 128u) >> 8;
    }
    *amp = (uint32_t)(((uint64_t)hi * sl_mag_tab[(t + 128u) >> 8] + 16384u) >> 15);
    if (swap) {
        a = (1u << 30) - a;
    }
    if (x < 0) {
        a = (1u << 31) - a;
    }
    if (y < 0) {
        a = 0u - a;
    }
    return a;
}

uint32_t pde_sl_fx_atan2(int32_t y, int32_t x, uint32_t *amp)
{
    uint32_t m;
    uint32_t a = fx_atan2(y, x, &m);
    if (amp != NULL) {
        *amp = m;
    }
    return a;
}

/* ---- where a block's pixels come from ------------------------------------------------ */

/* Y8 and Y16 rows are read in place; a packed row's block is unpacked into a small
 * array of native uint16 first (its only copy, in L1). */
enum { SRC_U8 = 0, SRC_U16LE = 1, SRC_N16 = 2 };

SL_INLINE int32_t px(const uint8_t *restrict src, int i, int kind, uint32_t mask)
{
    if (kind == SRC_U8) {
        return src[i];
    }
    uint16_t v;
    if (kind == SRC_N16) {
        pde_memcpy(&v, src + 2 * i, 2);
        return v;
    }
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    pde_memcpy(&v, src + 2 * i, 2);
#else
    v = (uint16_t)(src[2 * i] | src[2 * i + 1] << 8);
#endif
    return (int32_t)(v & mask);
}

static void unpack(const uint8_t *row, pde_sl_pixfmt format, int x0, int n, uint16_t *restrict v)
{
    if (format == PDE_SL_Y10P) {
        const uint8_t *p = row + (x0 / 4) * 5;
        for (int i = 0; i < n; i += 4, p += 5) {
            unsigned lo = p[4];
            v[i] = (uint16_t)(p[0] << 2 | (lo & 3u));
            v[i + 1] = (uint16_t)(p[1] << 2 | ((lo >> 2) & 3u));
            v[i + 2] = (uint16_t)(p[2] << 2 | ((lo >> 4) & 3u));
            v[i + 3] = (uint16_t)(p[3] << 2 | (lo >> 6));
        }
    } else if (format == PDE_SL_YUYV) {
        const uint8_t *p = row + 2 * x0;
        for (int i = 0; i < n; i++) {
            v[i] = p[2 * i];
        }
    } else {
        const uint8_t *p = row + (x0 / 2) * 3;
        for (int i = 0; i < n; i += 2, p += 3) {
            unsigned lo = p[2];
            v[i] = (uint16_t)(p[0] << 4 | (lo & 15u));
            v[i + 1] = (uint16_t)(p[1] << 4 | (lo >> 4));
        }
    }
}

/* ---- per-frame operations on one block ------------------------------------------------ */

/* A Gray comparison, its parameters hoisted out of the loops: the signed contrast is
 * (v - other) negated when neg (positive: bit set), the bit is weak below ref >> wsh,
 * and the pixel is inconsistent above (ref >> o1) + (ref >> o2) + slack (a pair's
 * contrast cannot exceed white - black, a single pattern's half of it). */
typedef struct sl_gray_op {
    int32_t neg, slack, margin;
    unsigned j, wsh, o1, o2;
    bool first;
} sl_gray_op;

static void gray_op_of(const pde_sl_decoder *d, int k, sl_gray_op *g)
{
    const uint8_t fl = d->first[k];
    const bool single = d->op[k] == SL_OP_SINGLE;
    g->neg = !single && (fl & SL_F_POS_FIRST) != 0u ? -1 : 0;
    g->slack = d->min_contrast < 8192 ? d->min_contrast : 8192;
    g->j = d->arg[k];
    g->wsh = (unsigned)d->weak_shift + (single ? 3u : 0u);
    g->margin = single ? d->single_margin : 0;
    g->o1 = single ? 1u : 0u;
    g->o2 = (single ? 3u : 2u) - (d->hand_held ? 1u : 0u); /* hand-held: +50% (sl.h) */
    g->first = (fl & SL_F_CODE) != 0u;
}

/* 16-bit arithmetic: inputs of at most 14 bits, a 16-bit code word */
SL_INLINE void k_gray_narrow(const uint8_t *restrict src, int kind, uint32_t mask,
                             const uint16_t *restrict other, const uint16_t *restrict ref,
                             uint16_t *restrict code, int n, const sl_gray_op *g)
{
    const int16_t neg = (int16_t)g->neg, slack = (int16_t)g->slack, margin = (int16_t)g->margin;
    const unsigned wsh = g->wsh, o1 = g->o1, o2 = g->o2;
    const uint16_t bj = (uint16_t)(1u << g->j), wj = (uint16_t)(1u << (g->j + SL_C16_WS));
    const uint16_t fj = (uint16_t)(1u << SL_C16_FLAG);
    uint16_t w[SL_BLK];
    SL_IVDEP
    for (int i = 0; i < n; i++) {
        int16_t dv = (int16_t)(px(src, i, kind, mask) - other[i]);
        dv = (int16_t)((dv ^ neg) - neg);
        int16_t ad = (int16_t)(dv < 0 ? -dv : dv);
        int16_t r = (int16_t)ref[i];
        int16_t wl = (int16_t)((r >> wsh) + margin);
        int16_t ol = (int16_t)((r >> o1) + (r >> o2) + slack);
        w[i] = (uint16_t)((dv > 0 ? bj : 0u) | (ad < wl ? wj : 0u) | (ad > ol ? fj : 0u));
    }
    if (g->first) {
        SL_IVDEP
        for (int i = 0; i < n; i++) {
            code[i] = w[i];
        }
    } else {
        SL_IVDEP
        for (int i = 0; i < n; i++) {
            code[i] = (uint16_t)(code[i] | w[i]);
        }
    }
}

/* 32-bit arithmetic: any depth, a 16- or 32-bit code word */
SL_INLINE uint32_t gray_word(int32_t v, int32_t other, int32_t r, const sl_gray_op *g,
                             unsigned ws, unsigned flag)
{
    int32_t dv = ((v - other) ^ g->neg) - g->neg;
    int32_t ad = dv < 0 ? -dv : dv;
    int32_t wl = (r >> g->wsh) + g->margin, ol = (r >> g->o1) + (r >> g->o2) + g->slack;
    return (uint32_t)(dv > 0) << g->j | (uint32_t)(ad < wl) << (g->j + ws) |
           (uint32_t)(ad > ol) << flag;
}

SL_INLINE void k_gray_wide(const uint8_t *restrict src, int kind, uint32_t mask,
                           const uint16_t *restrict other, const uint16_t *restrict ref,
                           uint16_t *restrict c16, uint32_t *restrict c32, int n,
                           const sl_gray_op *g)
{
    const sl_gray_op o = *g;
    SL_IVDEP
    for (int i = 0; i < n; i++) {
        int32_t r = ref[i] == SL_REF_SAT ? 0 : ref[i];
        if (c16 != NULL) {
            uint32_t w = gray_word(px(src, i, kind, mask), other[i], r, &o, SL_C16_WS, SL_C16_FLAG);
            c16[i] = (uint16_t)(o.first ? w : (c16[i] | w));
        } else {
            uint32_t w = gray_word(px(src, i, kind, mask), other[i], r, &o, SL_C32_WS, SL_C32_FLAG);
            c32[i] = o.first ? w : (c32[i] | w);
        }
    }
}

/* compact 4-step phase: acc +-= v (C for even steps, S for odd), r +-= v; the signs as
 * masks (0: add, -1: subtract) */
SL_INLINE void phase_loop(const uint8_t *restrict src, int kind, uint32_t mask,
                          int16_t *restrict acc, int16_t *restrict r, int n, int16_t sa,
                          int16_t sr, const bool fa, const bool fr)
{
    SL_IVDEP
    for (int i = 0; i < n; i++) {
        int16_t v = (int16_t)px(src, i, kind, mask);
        int16_t a = (int16_t)((v ^ sa) - sa), b = (int16_t)((v ^ sr) - sr);
        acc[i] = fa ? a : (int16_t)(acc[i] + a);
        r[i] = fr ? b : (int16_t)(r[i] + b);
    }
}

SL_INLINE void k_phase_narrow(const uint8_t *restrict src, int kind, uint32_t mask,
                              int16_t *restrict acc, int16_t *restrict r, int n, int16_t sa,
                              int16_t sr, bool first_acc, bool first_r)
{
    /* the first-touch flags as constants, so that each loop is branch-free */
    if (first_acc && first_r) {
        phase_loop(src, kind, mask, acc, r, n, sa, sr, true, true);
    } else if (first_acc) {
        phase_loop(src, kind, mask, acc, r, n, sa, sr, true, false);
    } else if (first_r) {
        phase_loop(src, kind, mask, acc, r, n, sa, sr, false, true);
    } else {
        phase_loop(src, kind, mask, acc, r, n, sa, sr, false, false);
    }
}

SL_INLINE void k_phase_wide(const uint8_t *restrict src, int kind, uint32_t mask,
                            int32_t *restrict c, int32_t *restrict s, int32_t *restrict r, int n,
                            int32_t wc, int32_t ws, int32_t rs, bool first)
{
    SL_IVDEP
    for (int i = 0; i < n; i++) {
        int32_t v = px(src, i, kind, mask);
        c[i] = (first ? 0 : c[i]) + wc * v;
        s[i] = (first ? 0 : s[i]) + ws * v;
        if (r != NULL) {
            r[i] = (first ? 0 : r[i]) + ((v ^ rs) - rs);
        }
    }
}

/* 3-step phase in int16: C' += 2v (step 0) or -v, S' += v (step 1) or -v (step 2);
 * the first touch of a sum stores instead of adding (step 0 leaves S' alone) */
SL_INLINE void k_phase3(const uint8_t *restrict src, int kind, uint32_t mask,
                        int16_t *restrict c, int16_t *restrict s, int n, int step, bool fc,
                        bool fs)
{
    if (step == 0) {
        SL_IVDEP
        for (int i = 0; i < n; i++) {
            int16_t v = (int16_t)px(src, i, kind, mask);
            c[i] = (int16_t)((fc ? 0 : c[i]) + 2 * v);
        }
        return;
    }
    const int16_t ss = (int16_t)(step == 1 ? 0 : -1);
    SL_IVDEP
    for (int i = 0; i < n; i++) {
        int16_t v = (int16_t)px(src, i, kind, mask);
        c[i] = (int16_t)((fc ? 0 : c[i]) - v);
        s[i] = (int16_t)((fs ? 0 : s[i]) + ((v ^ ss) - ss));
    }
}

/* no references: the peak of the phase frames, the saturation mark where one reached
 * sat (the mark, 0xFFFF, is above every value) */
SL_INLINE void k_peak(const uint8_t *restrict src, int kind, uint32_t mask, uint16_t *restrict ref,
                      int n, int32_t sat, bool first)
{
    SL_IVDEP
    for (int i = 0; i < n; i++) {
        int32_t v = px(src, i, kind, mask);
        int32_t m = v >= sat ? (int32_t)SL_REF_SAT : v;
        int32_t r = first ? 0 : ref[i];
        ref[i] = (uint16_t)(m > r ? m : r);
    }
}

#if SL_SIMD
/* 8 pixels from src at i as int16 lanes */
SL_INLINE sl_v8 vpx(const uint8_t *src, int i, int kind, int16_t mask)
{
    sl_v8 v;
    if (kind == SRC_U8) {
        sl_b8 b;
        __builtin_memcpy(&b, src + i, 8);
        return __builtin_convertvector(b, sl_v8);
    }
    __builtin_memcpy(&v, src + 2 * i, 16);
    return kind == SRC_U16LE ? v & mask : v;
}

/* a - b in 16-bit lanes, wrapping (modulo 2^16, as the scalar path's int32 difference is
 * whenever it fits 16 bits; unsigned lanes, so the wrap is defined behaviour) */
typedef uint16_t sl_u8v __attribute__((vector_size(16)));
SL_INLINE sl_v8 vsub(sl_v8 a, sl_v8 b)
{
    return (sl_v8)((sl_u8v)a - (sl_u8v)b);
}

SL_INLINE sl_v8 vload(const void *p)
{
    sl_v8 v;
    __builtin_memcpy(&v, p, 16);
    return v;
}

SL_INLINE void vstore(void *p, sl_v8 v)
{
    __builtin_memcpy(p, &v, 16);
}

/* k_gray_narrow on a full block */
static void v_gray(const uint8_t *restrict src, int kind, uint32_t mask,
                   const uint16_t *restrict other, const uint16_t *restrict ref,
                   uint16_t *restrict code, const sl_gray_op *g)
{
    const int16_t m16 = (int16_t)mask, neg = (int16_t)g->neg, slack = (int16_t)g->slack;
    const int16_t margin = (int16_t)g->margin;
    const int wsh = (int)g->wsh, o1 = (int)g->o1, o2 = (int)g->o2;
    const int16_t bj = (int16_t)(1u << g->j), wj = (int16_t)(1u << (g->j + SL_C16_WS));
    const int16_t fj = (int16_t)(1u << SL_C16_FLAG);
    for (int i = 0; i < SL_BLK; i += 8) {
        sl_v8 dv = vsub(vpx(src, i, kind, m16), vload(other + i));
        dv = vsub(dv ^ neg, (sl_v8){0} + neg);
        sl_v8 sg = dv >> 15;
        sl_v8 ad = vsub(dv ^ sg, sg);
        sl_v8 r = vload(ref + i);
        sl_v8 wl = (r >> wsh) + margin, ol = (r >> o1) + (r >> o2) + slack;
        sl_v8 w = ((dv > 0) & bj) | ((ad < wl) & wj) | ((ad > ol) & fj);
        vstore(code + i, g->first ? w : vload(code + i) | w);
    }
}

/* k_gray_wide into 32-bit code words on a full block, for inputs of at most 14 bits
 * (the comparisons in 16-bit lanes, exact there; the words widened to 32 bits) */
typedef int16_t sl_g4 __attribute__((vector_size(8)));
typedef int32_t sl_w4 __attribute__((vector_size(16)));

static void v_gray32(const uint8_t *restrict src, int kind, uint32_t mask,
                     const uint16_t *restrict other, const uint16_t *restrict ref,
                     uint32_t *restrict code, const sl_gray_op *g)
{
    const int16_t m16 = (int16_t)mask, neg = (int16_t)g->neg, slack = (int16_t)g->slack;
    const int16_t margin = (int16_t)g->margin;
    const int wsh = (int)g->wsh, o1 = (int)g->o1, o2 = (int)g->o2;
    const int j = (int)g->j;
    for (int i = 0; i < SL_BLK; i += 8) {
        sl_v8 dv = vsub(vpx(src, i, kind, m16), vload(other + i));
        dv = vsub(dv ^ neg, (sl_v8){0} + neg);
        sl_v8 sg = dv >> 15;
        sl_v8 ad = vsub(dv ^ sg, sg);
        sl_v8 r = vload(ref + i);
        r &= ~(r == -1); /* the saturation mark reads as 0, as in k_gray_wide */
        sl_v8 wl = (r >> wsh) + margin, ol = (r >> o1) + (r >> o2) + slack;
        const sl_v8 t3 = ((dv > 0) & 1) | ((ad < wl) & 2) | ((ad > ol) & 4);
        for (int h = 0; h < 2; h++) {
            sl_g4 q;
            __builtin_memcpy(&q, (const int16_t *)&t3 + 4 * h, 8);
            const sl_w4 t = __builtin_convertvector(q, sl_w4);
            const sl_w4 w = ((t & 1) << j) | (((t >> 1) & 1) << (j + SL_C32_WS)) |
                            (((t >> 2) & 1) << SL_C32_FLAG);
            sl_w4 o;
            __builtin_memcpy(&o, code + i + 4 * h, 16);
            o = g->first ? w : (o | w);
            __builtin_memcpy(code + i + 4 * h, &o, 16);
        }
    }
}

/* phase_loop on a full block */
static void v_phase(const uint8_t *restrict src, int kind, uint32_t mask, int16_t *restrict acc,
                    int16_t *restrict r, int16_t sa, int16_t sr, bool fa, bool fr)
{
    const int16_t m16 = (int16_t)mask;
    const sl_v8 ka = fa ? (sl_v8){0} : ~(sl_v8){0}, kr = fr ? (sl_v8){0} : ~(sl_v8){0};
    for (int i = 0; i < SL_BLK; i += 8) {
        sl_v8 v = vpx(src, i, kind, m16);
        vstore(acc + i, (vload(acc + i) & ka) + ((v ^ sa) - sa));
        vstore(r + i, (vload(r + i) & kr) + ((v ^ sr) - sr));
    }
}
#endif

/* One frame's operation over n pixels read from src, starting at state index base. */
SL_INLINE void apply(const pde_sl_decoder *d, int k, const uint8_t *restrict src, int kind,
                     size_t base, int n)
{
    const uint8_t op = d->op[k], fl = d->first[k];
    const uint32_t mask = (1u << d->bits) - 1u;
    switch (op) {
    case SL_OP_REF_STORE: {
        uint16_t *restrict ref = d->ref + base;
        if (fl & SL_F_WHITE) {
            const int32_t sat = d->sat_level;
            SL_IVDEP
            for (int i = 0; i < n; i++) {
                int32_t v = px(src, i, kind, mask);
                ref[i] = (uint16_t)(v >= sat ? (int32_t)SL_REF_SAT : v);
            }
        } else {
            SL_IVDEP
            for (int i = 0; i < n; i++) {
                ref[i] = (uint16_t)px(src, i, kind, mask);
            }
        }
        break;
    }
    case SL_OP_WHITE_SECOND:
    case SL_OP_BLACK_SECOND: {
        uint16_t *restrict ref = d->ref + base;
        uint16_t *restrict mid = d->mid != NULL ? d->mid + base : NULL;
        if (mid != NULL) {
            SL_IVDEP
            for (int i = 0; i < n; i++) {
                mid[i] = (uint16_t)((px(src, i, kind, mask) + (int32_t)ref[i] + 1) >> 1);
            }
        }
        if (op == SL_OP_WHITE_SECOND) {
            const int32_t sat = d->sat_level;
            SL_IVDEP
            for (int i = 0; i < n; i++) {
                int32_t w = px(src, i, kind, mask), b = ref[i];
                ref[i] = (uint16_t)(w >= sat ? (int32_t)SL_REF_SAT : w > b ? w - b : 0);
            }
        } else {
            SL_IVDEP
            for (int i = 0; i < n; i++) {
                int32_t w = ref[i], b = px(src, i, kind, mask);
                ref[i] = (uint16_t)(w == (int32_t)SL_REF_SAT ? w : w > b ? w - b : 0);
            }
        }
        break;
    }
    case SL_OP_PAIR_FIRST: {
        uint16_t *restrict pend = d->pend + base;
        SL_IVDEP
        for (int i = 0; i < n; i++) {
            pend[i] = (uint16_t)px(src, i, kind, mask);
        }
        break;
    }
    case SL_OP_PAIR_SECOND:
    case SL_OP_SINGLE: {
        sl_gray_op g;
        gray_op_of(d, k, &g);
        const uint16_t *other = (op == SL_OP_SINGLE ? d->mid : d->pend) + base;
        if (d->code16 != NULL && d->bits <= 14) {
#if SL_SIMD
            if (n == SL_BLK && !d->scalar) {
                v_gray(src, kind, mask, other, d->ref + base, d->code16 + base, &g);
                break;
            }
#endif
            k_gray_narrow(src, kind, mask, other, d->ref + base, d->code16 + base, n, &g);
        } else {
#if SL_SIMD
            if (n == SL_BLK && !d->scalar && d->code16 == NULL && d->bits <= 14 &&
                g.margin >= -8192 && g.margin <= 8192) {
                v_gray32(src, kind, mask, other, d->ref + base, d->code32 + base, &g);
                break;
            }
#endif
            k_gray_wide(src, kind, mask, other, d->ref + base,
                        d->code16 != NULL ? d->code16 + base : NULL,
                        d->code32 != NULL ? d->code32 + base : NULL, n, &g);
        }
        break;
    }
    case SL_OP_PHASE: {
        const int s = d->arg[k];
        const pde_sl_seq *sq = &d->seq[d->sqi[k]];
        if ((fl & SL_F_PEAK) != 0u) {
            k_peak(src, kind, mask, d->ref + base, n, d->sat_level, (fl & SL_F_PEAK_FIRST) != 0u);
        }
        if (sq->compact == 4) {
            int16_t *acc = (s % 2 == 0 ? sq->c16 : sq->s16) + base;
            int16_t sa = (int16_t)(s < 2 ? 0 : -1), sr = (int16_t)(s % 2 == 0 ? 0 : -1);
            bool first_acc = (fl & (s % 2 == 0 ? SL_F_C : SL_F_S)) != 0u;
#if SL_SIMD
            if (n == SL_BLK && !d->scalar) {
                v_phase(src, kind, mask, acc, sq->r16 + base, sa, sr, first_acc, (fl & SL_F_R) != 0u);
                break;
            }
#endif
            k_phase_narrow(src, kind, mask, acc, sq->r16 + base, n, sa, sr, first_acc,
                           (fl & SL_F_R) != 0u);
        } else if (sq->compact == 3) {
            k_phase3(src, kind, mask, sq->c16 + base, sq->s16 + base, n, s,
                     (fl & SL_F_C) != 0u, (fl & SL_F_S) != 0u);
        } else {
            k_phase_wide(src, kind, mask, sq->c32 + base, sq->s32 + base,
                         sq->even ? sq->r32 + base : NULL, n, sq->wc[s], sq->ws[s],
                         s % 2 == 0 ? 0 : -1, (fl & SL_F_C) != 0u);
        }
        break;
    }
    default:
        break;
    }
}

/* Frame k over rows y0..y1-1. */
static void feed_rows(const pde_sl_decoder *d, int k, const pde_sl_frame *f, int y0, int y1)
{
    if (d->op[k] == SL_OP_SKIP) {
        return;
    }
    const int w = d->width, tail = w % SL_BLK, full = w - tail;
    uint16_t v[SL_BLK];
    for (int y = y0; y < y1; y++) {
        const uint8_t *row = f->data + (size_t)y * (size_t)f->stride;
        const size_t base = (size_t)y * (size_t)w;
        switch (f->format) {
        case PDE_SL_Y8:
            for (int x0 = 0; x0 < full; x0 += SL_BLK) {
                apply(d, k, row + x0, SRC_U8, base + (size_t)x0, SL_BLK);
            }
            if (tail) {
                apply(d, k, row + full, SRC_U8, base + (size_t)full, tail);
            }
            break;
        case PDE_SL_Y16:
            for (int x0 = 0; x0 < full; x0 += SL_BLK) {
                apply(d, k, row + 2 * x0, SRC_U16LE, base + (size_t)x0, SL_BLK);
            }
            if (tail) {
                apply(d, k, row + 2 * full, SRC_U16LE, base + (size_t)full, tail);
            }
            break;
        default:
            for (int x0 = 0; x0 < full; x0 += SL_BLK) {
                unpack(row, f->format, x0, SL_BLK, v);
                apply(d, k, (const uint8_t *)v, SRC_N16, base + (size_t)x0, SL_BLK);
            }
            if (tail) {
                unpack(row, f->format, full, tail, v);
                apply(d, k, (const uint8_t *)v, SRC_N16, base + (size_t)full, tail);
            }
            break;
        }
    }
}

/* ---- checks of the inputs ---------------------------------------------------------------- */

static int check_frame(const pde_sl_decoder *d, const pde_sl_frame *f)
{
    if (f == NULL || f->data == NULL || f->width != d->width || f->height != d->height ||
        f->bit_depth != d->bits) {
        return PDE_EINVAL;
    }
    switch (f->format) {
    case PDE_SL_Y8:
        if (d->bits != 8) {
            return PDE_EINVAL;
        }
        break;
    case PDE_SL_Y16:
        break;
    case PDE_SL_Y10P:
        if (d->bits != 10 || d->width % 4 != 0) {
            return PDE_EINVAL;
        }
        break;
    case PDE_SL_Y12P:
        if (d->bits != 12 || d->width % 2 != 0) {
            return PDE_EINVAL;
        }
        break;
    case PDE_SL_YUYV:
        if (d->bits != 8 || d->width % 2 != 0) {
            return PDE_EINVAL;
        }
        break;
    default:
        return PDE_EINVAL;
    }
    size_t row = pde_sl_row_bytes(f->format, f->width);
    if (f->stride < 0 || (size_t)f->stride < row) {
        return PDE_EINVAL;
    }
    if (f->size < (size_t)(f->height - 1) * (size_t)f->stride + row) {
        return PDE_EINVAL;
    }
    return 0;
}

static int check_pattern(const pde_sl_decoder *d, int k, const pde_pattern *p)
{
    if (k >= d->count) {
        return PDE_EORDER;
    }
    if (p != NULL && (sl_key(p) != d->key[k] || sl_period_bits(p) != d->pbits[k])) {
        return PDE_EORDER;
    }
    return 0;
}

int pde_sl_set_vector(pde_sl_decoder *dec, bool on)
{
    if (dec == NULL) {
        return PDE_EINVAL;
    }
    dec->scalar = on ? 0 : 1;
    return 0;
}

bool pde_sl_reads(const pde_sl_decoder *dec, int k)
{
    return dec != NULL && k >= 0 && k < dec->count && dec->op[k] != SL_OP_SKIP;
}

/* A frame the decoder passes over may come without samples (sl.h, pde_sl_reads); one
 * given with samples is checked as any other. */
static int check_frame_k(const pde_sl_decoder *d, int k, const pde_sl_frame *f)
{
    if (k < d->count && d->op[k] == SL_OP_SKIP && (f == NULL || f->data == NULL)) {
        return 0;
    }
    return check_frame(d, f);
}

int pde_sl_feed(pde_sl_decoder *dec, const pde_sl_frame *frame, const pde_pattern *pattern)
{
    if (dec == NULL) {
        return PDE_EINVAL;
    }
    int err = check_pattern(dec, dec->next, pattern);
    if (err) {
        return err;
    }
    err = check_frame_k(dec, dec->next, frame);
    if (err) {
        return err;
    }
    feed_rows(dec, dec->next, frame, 0, dec->height);
    dec->next++;
    return 0;
}

static int check_all(const pde_sl_decoder *d, const pde_sl_frame *frames, const pde_pattern *patterns,
                     int count)
{
    if (frames == NULL || count < 0) {
        return PDE_EINVAL;
    }
    for (int i = 0; i < count; i++) {
        int err = check_pattern(d, d->next + i, patterns != NULL ? &patterns[i] : NULL);
        if (err) {
            return err;
        }
        err = check_frame_k(d, d->next + i, &frames[i]);
        if (err) {
            return err;
        }
    }
    return 0;
}

static int band_rows(const pde_sl_decoder *d)
{
    size_t per_row = (size_t)d->width * 16u; /* state of up to 16 bytes per pixel */
    size_t rows = SL_BAND_BYTES / per_row;
    return rows < 1u ? 1 : (int)rows;
}

int pde_sl_feed_all(pde_sl_decoder *dec, const pde_sl_frame *frames, const pde_pattern *patterns,
                    int count)
{
    if (dec == NULL) {
        return PDE_EINVAL;
    }
    int err = check_all(dec, frames, patterns, count);
    if (err) {
        return err;
    }
    const int band = band_rows(dec);
    for (int y0 = 0; y0 < dec->height; y0 += band) {
        int y1 = y0 + band < dec->height ? y0 + band : dec->height;
        for (int i = 0; i < count; i++) {
            feed_rows(dec, dec->next + i, &frames[i], y0, y1);
        }
    }
    dec->next += count;
    return 0;
}

/* ---- the fixed-point finish ------------------------------------------------------------- */

/* Sequence sq's sums at pixel i, in the general path's scale (int32, Q(q)); r: the
 * N/2 harmonic (0 for odd N). The 3-step int16 sums give the same values exactly. */
static inline void fx_sums(const pde_sl_seq *sq, size_t i, int32_t *c, int32_t *s, int32_t *r)
{
    if (sq->compact == 4) {
        *c = sq->c16[i];
        *s = sq->s16[i];
        *r = sq->r16[i];
    } else if (sq->compact == 3) {
        *c = (int32_t)sq->c16[i] * ((int32_t)1 << (sq->q - 1));
        *s = (int32_t)sq->s16[i] * sq->ws[1];
        *r = 0;
    } else {
        *c = sq->c32[i];
        *s = sq->s32[i];
        *r = sq->even ? sq->r32[i] : 0;
    }
}

/* The position (Q16.16, int64) that binary angle a gives at period p_q16 (< 2^47):
 * a / 2^32 p - 1/2 px. */
static inline int64_t fx_pos(uint32_t a, int64_t p_q16)
{
    int64_t hi = (int64_t)(a >> 16) * p_q16;
    int64_t lo = ((int64_t)(a & 0xFFFFu) * p_q16 + 32768) >> 16;
    return ((hi + lo + 32768) >> 16) - 32768;
}

/* Temporal unwrapping: each sequence's phase and checks, then the stages (sl.h). The
 * modulation is the finest sequence's; k the period index of the finest sequence (for
 * the direction check). */
static int fx_temporal(const sl_fin *f, size_t i, uint32_t ref, int32_t *x_out, uint32_t *mod_out,
                       uint32_t *k_out, const uint32_t *pa, const uint32_t *pc)
{
    uint32_t a[3] = {0, 0, 0}, amin = 0xFFFFFFFFu;
    for (int q = 0; q < f->nseq; q++) {
        const pde_sl_seq *sq = &f->seq[q];
        int32_t c, s, r;
        fx_sums(sq, i, &c, &s, &r);
        uint32_t cs;
        if (pa != NULL) {
            /* computed in vectors (fx_vat_seqs), sequence q at stride SL_BLK */
            a[q] = pa[q * SL_BLK];
            cs = pc[q * SL_BLK];
        } else {
            a[q] = fx_atan2(s, c, &cs);
        }
        uint32_t amp = (uint32_t)(((uint64_t)cs * sq->mod_scale_q32 + 0x80000000u) >> 32);
        if (q == 0) {
            *mod_out = amp;
        }
        int st = sl_check_phase_seq(f, sq, ref, amp, cs, r < 0 ? 0u - (uint32_t)r : (uint32_t)r);
        if (st != PDE_SL_VALID) {
            return st;
        }
        amin = amp < amin ? amp : amin;
    }
    int64_t x = 0;
    for (int g = 0; g < f->nstage; g++) {
        const pde_sl_stage *sg = &f->stage[g];
        uint32_t ang = 0;
        for (int q = 0; q < f->nseq; q++) {
            ang += (uint32_t)(int32_t)sg->coef[q] * a[q];
        }
        int64_t frac = fx_pos(ang, sg->period_q16);
        if (g == 0) {
            x = frac;
        } else {
            int64_t prev = x < -((int64_t)1 << 30) ? -((int64_t)1 << 30)
                         : x > ((int64_t)1 << 30) ? ((int64_t)1 << 30) : x;
            int64_t n = sl_floor_shift((prev - frac) * sg->inv_period_q48 + ((int64_t)1 << 47), 48);
            x = frac + n * sg->period_q16;
            int64_t dev = prev - x;
            dev = dev < 0 ? -dev : dev;
            if (dev > sg->period_q16 / 4) {
                return PDE_SL_MISMATCH;
            }
            if (g == f->nstage - 1) {
                *k_out = (uint32_t)n;
            }
        }
        if (sg->need_amp > amin) {
            return PDE_SL_SHADOW; /* too weak a cue to unwrap the next period */
        }
    }
    if (x < -((int64_t)1 << 30) || x > ((int64_t)1 << 30)) {
        return PDE_SL_OUTSIDE;
    }
    *x_out = (int32_t)x;
    return PDE_SL_VALID;
}

/* One pixel. The layout flags are parameters so that the row loop below can be
 * instantiated for the standard set's layout with them as constants. level: the Gray
 * level of x (sl.h). */
SL_INLINE int fx_pixel(const sl_fin *f, size_t i, int32_t *x_out, uint32_t *mod_out,
                       uint32_t *k_out, int *level, const bool has_gray, const bool has_phase,
                       const bool compact, const bool even, const bool c16, const uint32_t *pa,
                       const uint32_t *pc)
{
    uint32_t ref = f->ref[i], g = 0, weak = 0;
    bool flag = false;
    if (has_gray) {
        uint32_t w = c16 ? f->code16[i] : f->code32[i];
        uint32_t ws = c16 ? SL_C16_WS : SL_C32_WS, fl = c16 ? SL_C16_FLAG : SL_C32_FLAG;
        g = w & f->gmask;
        weak = (w >> ws) & f->gmask;
        flag = ((w >> fl) & 1u) != 0u;
    }
    *mod_out = ref == SL_REF_SAT ? 0u : ref / 2u;
    int st = sl_check_refs(f, ref, flag);
    if (st != PDE_SL_VALID) {
        return st;
    }
    int32_t x = 0;
    if (has_phase && f->nstage > 1) {
        st = fx_temporal(f, i, ref, &x, mod_out, k_out, pa, pc);
        if (st != PDE_SL_VALID) {
            return st;
        }
        if (!sl_inside(f, x)) {
            return PDE_SL_OUTSIDE;
        }
        *x_out = x;
        return PDE_SL_VALID;
    }
    if (has_phase) {
        int32_t c, s, r;
        if (compact) {
            c = f->c16[i];
            s = f->s16[i];
            r = even ? f->r16[i] : 0;
        } else {
            fx_sums(&f->seq[0], i, &c, &s, &r);
        }
        uint32_t cs;
        uint32_t th = fx_atan2(s, c, &cs);
        uint32_t amp = (uint32_t)(((uint64_t)cs * f->mod_scale_q32 + 0x80000000u) >> 32);
        *mod_out = amp;
        st = sl_check_phase(f, ref, amp, cs, r < 0 ? 0u - (uint32_t)r : (uint32_t)r);
        if (st != PDE_SL_VALID) {
            return st;
        }
        x = (int32_t)(((uint64_t)th * (uint32_t)f->period_q16 + 0x80000000u) >> 32) - 32768;
    }
    uint32_t k = 0;
    if (has_gray) {
        k = sl_gray_to_binary(g);
        if (has_phase) {
            int32_t centre = sl_block_centre_q16(f, k);
            int64_t diff = (int64_t)centre - x;
            int64_t n = sl_floor_shift(diff * f->inv_period_q48 + ((int64_t)1 << 47), 48);
            x = (int32_t)(x + n * f->period_q16);
            st = sl_check_bits(f, g, weak, x);
        } else {
            st = sl_gray_level(f, g, weak, &x, level);
        }
        if (st != PDE_SL_VALID) {
            return st;
        }
    }
    if (!sl_inside(f, x)) {
        return PDE_SL_OUTSIDE;
    }
    *x_out = x;
    /* Gray alone: the block at the pixel's level (the bits below it are dropped) */
    *k_out = has_gray && !has_phase ? k >> (unsigned)(*level - f->low_bit) : k;
    return PDE_SL_VALID;
}

/* The counts and the direction check of n pixels (their status, x and block k already
 * written); prev, xp, kp carry the row's last pixel across calls. Branch-free, and the
 * counts in four interleaved histograms, so that runs of one status do not chain. */
static inline void fx_tally(sl_tally *t, const uint8_t *st, const int32_t *x, const uint32_t *k,
                            int n, bool *prev, int32_t *xp, uint32_t *kp)
{
    uint32_t h[4][PDE_SL_NSTATUS + 1] = {{0}};
    int64_t din = 0, dcr = 0;
    uint32_t nin = 0, ncr = 0;
    bool pv = *prev;
    int32_t px = *xp;
    uint32_t pk = *kp;
    for (int i = 0; i < n; i++) {
        h[i & 3][st[i]]++;
        bool ok = st[i] == PDE_SL_VALID;
        bool both = ok && pv;
        bool same = k[i] == pk, moved = x[i] != px;
        int sx = (x[i] > px) - (x[i] < px), sk = (k[i] > pk) - (k[i] < pk);
        din += both && same ? sx : 0;
        nin += both && same && moved;
        dcr += both && !same ? sk : 0;
        ncr += both && !same;
        pv = ok;
        px = x[i];
        pk = k[i];
    }
    for (int s = 0; s < PDE_SL_NSTATUS; s++) {
        t->counts[s] += h[0][s] + h[1][s] + h[2][s] + h[3][s];
    }
    t->dir_in += din;
    t->dir_cross += dcr;
    t->n_in += nin;
    t->n_cross += ncr;
    *prev = pv;
    *xp = px;
    *kp = pk;
}

#if SL_SIMD
typedef int32_t sl_v4 __attribute__((vector_size(16)));
typedef uint32_t sl_u4 __attribute__((vector_size(16)));
typedef uint16_t sl_h4 __attribute__((vector_size(8)));
typedef int16_t sl_s4 __attribute__((vector_size(8)));
typedef int32_t sl_i2 __attribute__((vector_size(8)));
typedef double sl_d2 __attribute__((vector_size(16)));
typedef uint8_t sl_b16 __attribute__((vector_size(16)));
typedef int64_t sl_q2 __attribute__((vector_size(16)));
typedef uint64_t sl_uq2 __attribute__((vector_size(16)));

/* lanes of values in 0..32767 narrowed: a's then b's (SSE2: one pack instruction) */
SL_INLINE sl_v8 narrow16(sl_v4 a, sl_v4 b)
{
#if defined(__SSE2__)
    return (sl_v8)__builtin_ia32_packssdw128(a, b);
#else
    return (sl_v8){(int16_t)a[0], (int16_t)a[1], (int16_t)a[2], (int16_t)a[3],
                   (int16_t)b[0], (int16_t)b[1], (int16_t)b[2], (int16_t)b[3]};
#endif
}

/* lanes of values in 0..255 narrowed: a's then b's */
SL_INLINE sl_b16 narrow8(sl_v8 a, sl_v8 b)
{
#if defined(__SSE2__)
    return (sl_b16)__builtin_ia32_packuswb128(a, b);
#else
    return __builtin_shuffle((sl_b16)a, (sl_b16)b,
                             (sl_b16){0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30});
#endif
}
#define SL_PENDING 255

/* The period as a power of two of Gray blocks: P = 2^(L + p) px with p >= 1 (the
 * decoder requires 2^L <= P / 2) and L + p <= 14, else 0. */
static int fx_period_shift(const sl_fin *f)
{
    for (int p = 1; f->low_bit + p <= 14; p++) {
        if (f->period_q16 == (int32_t)1 << (f->low_bit + 16 + p)) {
            return p;
        }
    }
    return 0;
}

/* The layouts where the finish vectorises: Gray code (pairs or singles, 16- or 32-bit
 * words, any lowest bit L) with a 4-step phase in 16-bit sums whose period is 2^p Gray
 * blocks, so that the unwrapping is shifts and one correction. The same arithmetic as
 * fx_pixel, bit for bit. The standard set is p = 1, L = 4; opencv46 p = 4, L = 0. */
static bool fx_std(const sl_fin *f)
{
    const bool four = f->compact && f->even && f->steps == 4;
    const bool three = f->steps == 3 && f->seq[0].compact == 3 && f->seq[0].q >= 1;
    return f->has_gray && f->has_phase && f->nstage <= 1 && (four || three) &&
           f->period_q16 >= ((int32_t)2 << (f->low_bit + 16)) &&
           (f->code16 != NULL || f->gray_bits <= SL_C32_WS) &&
           f->residual_q8 <= 4096u && f->min_contrast < 16384u && f->min_modulation < 16384u;
}

SL_INLINE sl_v4 sel(sl_v4 m, sl_v4 a, sl_v4 b)
{
    return (m & a) | (~m & b);
}

SL_INLINE sl_v4 splat(int32_t v)
{
    return (sl_v4){v, v, v, v};
}

/* A vector block's outputs, counts and direction check (fx_tally's arithmetic) from its
 * x, Gray block and status in xs, ks, ss at 4.. (3: the row's previous pixel): x and the
 * status bytes written, the counts and the direction sums added to t; prev, xp, kp
 * carried. Returns the block's shadow count. */
SL_INLINE uint32_t fx_block_out(const int32_t *xs, const int32_t *ks, const int32_t *ss,
                                int32_t *restrict xo, uint8_t *restrict so, sl_tally *t,
                                bool *prev, int32_t *xp, uint32_t *kp)
{
    /* the outputs, the counts and the direction check (neighbour against neighbour
     * through the arrays shifted by one) */
    sl_v4 din = {0}, nin = {0}, dcr = {0}, ncr = {0}, n[7] = {{0}};
    _Static_assert(PDE_SL_NSTATUS == 7, "one count per status");
    for (int i = 0; i < SL_BLK; i += 4) {
        sl_v4 x, xq, k, kq, s, sq;
        __builtin_memcpy(&x, xs + 4 + i, 16);
        __builtin_memcpy(&xq, xs + 3 + i, 16);
        __builtin_memcpy(&k, ks + 4 + i, 16);
        __builtin_memcpy(&kq, ks + 3 + i, 16);
        __builtin_memcpy(&s, ss + 4 + i, 16);
        __builtin_memcpy(&sq, ss + 3 + i, 16);
        const sl_v4 va = s == PDE_SL_VALID, both = va & (sq == PDE_SL_VALID), same = k == kq;
        din += both & same & ((x < xq) - (x > xq));
        nin -= both & same & (x != xq);
        dcr += both & ~same & ((k < kq) - (k > kq));
        ncr -= both & ~same;
        n[0] -= s == 0; /* written out: the counts stay in registers */
        n[1] -= s == 1;
        n[2] -= s == 2;
        n[3] -= s == 3;
        n[4] -= s == 4;
        n[5] -= s == 5;
        n[6] -= s == 6;
        const sl_v4 xv = sel(va, x, splat(PDE_SL_X_INVALID));
        __builtin_memcpy(xo + i, &xv, 16);
    }
    /* the status bytes 16 at a time */
    for (int i = 0; i < SL_BLK; i += 16) {
        sl_v4 s0, s1, s2, s3;
        __builtin_memcpy(&s0, ss + 4 + i, 16);
        __builtin_memcpy(&s1, ss + 8 + i, 16);
        __builtin_memcpy(&s2, ss + 12 + i, 16);
        __builtin_memcpy(&s3, ss + 16 + i, 16);
        const sl_b16 s8 = narrow8(narrow16(s0, s1), narrow16(s2, s3));
        __builtin_memcpy(so + i, &s8, 16);
    }
    for (int j = 0; j < PDE_SL_NSTATUS; j++) {
        t->counts[j] += (uint32_t)(n[j][0] + n[j][1] + n[j][2] + n[j][3]);
    }
    t->dir_in += din[0] + din[1] + din[2] + din[3];
    t->n_in += (uint32_t)(nin[0] + nin[1] + nin[2] + nin[3]);
    t->dir_cross += dcr[0] + dcr[1] + dcr[2] + dcr[3];
    t->n_cross += (uint32_t)(ncr[0] + ncr[1] + ncr[2] + ncr[3]);
    *prev = ss[3 + SL_BLK] == PDE_SL_VALID;
    *xp = xs[3 + SL_BLK];
    *kp = (uint32_t)ks[3 + SL_BLK];
    return (uint32_t)(n[1][0] + n[1][1] + n[1][2] + n[1][3]);
}


/* fx_atan2 in vectors, in three steps with the same arithmetic (its tables' loads, the
 * only scalar part, are the caller's): the octant reduction of 4 lanes at i into hi, oct
 * and the division's operands (wide: |C|, |S| < 2^31, the numerator formed in doubles),
 * the division, and the angle out of the tables' entries and the octant. */
SL_INLINE void fx_vat_reduce(sl_v4 cx, sl_v4 sy, int i, int32_t *hi, int32_t *oct, int32_t *num,
                             int32_t *den, const bool wide)
{
    const sl_v4 mx = cx >> 31, my = sy >> 31;
    const sl_v4 ax = (cx ^ mx) - mx, ay = (sy ^ my) - my;
    const sl_v4 swap = ay > ax;
    const sl_v4 h = sel(swap, ay, ax), l = (ax ^ ay) ^ h;
    const sl_v4 zero = h == 0;
    /* the octant as masks: bit 0 swap, 1 x < 0, 2 y < 0, 3 hi = 0 */
    const sl_v4 o = (swap & 1) | (mx & 2) | (my & 4) | (zero & 8);
    const sl_v4 d = h - zero, n = wide ? l : (l << 16) + (h >> 1);
    __builtin_memcpy(hi + i, &h, 16);
    __builtin_memcpy(oct + i, &o, 16);
    __builtin_memcpy(num + i, &n, 16);
    __builtin_memcpy(den + i, &d, 16);
}

/* t = ((lo << 16) + hi / 2) / hi by IEEE double division, 2 lanes at a time: the
 * numerator (< 2^31) and hi (< 2^15) are exact, the rounded quotient (< 2^17) is
 * within 2^-36 of the exact one, and a quotient that is not an integer lies at
 * least 1/hi > 2^-15 below the next integer, so truncation gives the integer
 * quotient bit for bit (hi = 0: lo = 0, divided by 1) */
SL_INLINE void fx_vat_divide(const int32_t *num, const int32_t *den, const int32_t *hi,
                             uint32_t *tq, const bool wide)
{
    for (int i = 0; i < SL_BLK; i += 2) {
        sl_i2 n2, d2;
        __builtin_memcpy(&n2, num + i, 8);
        __builtin_memcpy(&d2, den + i, 8);
        sl_d2 nd = __builtin_convertvector(n2, sl_d2);
        if (wide) {
            /* (lo 2^16 + hi / 2) < 2^48, exact in a double; the quotient as above (the
             * distance to the next integer is at least 1/hi > 2^-31, the error < 2^-35) */
            sl_i2 h2;
            __builtin_memcpy(&h2, hi + i, 8);
            nd = nd * 65536.0 + __builtin_convertvector(h2 >> 1, sl_d2);
        }
        const sl_i2 q2 = __builtin_convertvector(nd / __builtin_convertvector(d2, sl_d2), sl_i2);
        __builtin_memcpy(tq + i, &q2, 8);
    }
}

/* the binary angle (2^32 = a turn) of the 4 lanes at i from the quotients tq, the atan
 * table's pairs ap (idx, idx + 1 per lane) and the octants oct */
SL_INLINE sl_v4 fx_vat_angle(const uint32_t *tq, const uint32_t *ap, const int32_t *oct, int i)
{
    sl_u4 tv, p0, p1;
    sl_v4 o;
    __builtin_memcpy(&tv, tq + i, 16);
    __builtin_memcpy(&p0, ap + 2 * i, 16);
    __builtin_memcpy(&p1, ap + 2 * i + 4, 16);
    __builtin_memcpy(&o, oct + i, 16);
    const sl_u4 a0 = __builtin_shuffle(p0, p1, (sl_u4){0, 2, 4, 6});
    const sl_u4 a1 = __builtin_shuffle(p0, p1, (sl_u4){1, 3, 5, 7});
    const sl_u4 fr = tv - (((tv >> 8) - (tv >> 16)) << 8);
    const sl_u4 a = a0 + (((a1 - a0) * fr + 128u) >> 8);
    /* the angle out of its octant: (a ^ m) - m is -a where m = -1; the same for
     * 2^30 - a and 2^31 - a mod 2^32 */
    const sl_v4 m1 = (o << 31) >> 31, m2 = (o << 30) >> 31, m4 = (o << 29) >> 31;
    const sl_v4 zero = (o << 28) >> 31;
    sl_u4 au = ((a ^ (sl_u4)m1) - (sl_u4)m1) + ((sl_u4)m1 & (1u << 30));
    au = ((au ^ (sl_u4)m2) - (sl_u4)m2) + ((sl_u4)m2 & (1u << 31));
    au = (au ^ (sl_u4)m4) - (sl_u4)m4;
    return (sl_v4)au & ~zero;
}

/* The temporal sets' sequences (compact 3- or 4-step sums) at pixels i0..i0+SL_BLK-1:
 * each sequence's fx_atan2 angle and |C + iS| into a[q SL_BLK + i], cs[q SL_BLK + i], for
 * fx_temporal. */
static void fx_vat_seqs(const sl_fin *f, size_t i0, uint32_t *a, uint32_t *cs)
{
    uint32_t ap[2 * SL_BLK], tq[SL_BLK];
    int32_t hi[SL_BLK], oct[SL_BLK], num[SL_BLK], den[SL_BLK];
    for (int q = 0; q < f->nseq; q++) {
        const pde_sl_seq *sq = &f->seq[q];
        const bool three = sq->compact == 3;
        const int32_t wc = three ? (int32_t)1 << (sq->q - 1) : 1, ws = three ? sq->ws[1] : 1;
        for (int i = 0; i < SL_BLK; i += 4) {
            sl_s4 c4, s4;
            __builtin_memcpy(&c4, sq->c16 + i0 + (size_t)i, 8);
            __builtin_memcpy(&s4, sq->s16 + i0 + (size_t)i, 8);
            fx_vat_reduce(__builtin_convertvector(c4, sl_v4) * wc,
                          __builtin_convertvector(s4, sl_v4) * ws, i, hi, oct, num, den, true);
        }
        fx_vat_divide(num, den, hi, tq, true);
        for (int i = 0; i < SL_BLK; i++) {
            const uint32_t tt = tq[i];
            __builtin_memcpy(ap + 2 * i, sl_atan_tab + ((tt >> 8) - (tt >> 16)), 8);
            cs[q * SL_BLK + i] = (uint32_t)(((uint64_t)(uint32_t)hi[i] * sl_mag_tab[(tt + 128u) >> 8] + 16384u) >> 15);
        }
        for (int i = 0; i < SL_BLK; i += 4) {
            const sl_v4 v = fx_vat_angle(tq, ap, oct, i);
            __builtin_memcpy(a + q * SL_BLK + i, &v, 16);
        }
    }
}

/* fx_vat_seqs applies: every sequence in compact sums, no Gray code */
static bool fx_temporal_vec(const sl_fin *f)
{
    if (!f->has_phase || f->has_gray || f->nstage <= 1 || f->nseq > 3) {
        return false;
    }
    for (int q = 0; q < f->nseq; q++) {
        if (f->seq[q].compact != 4 && !(f->seq[q].compact == 3 && f->seq[q].q >= 1)) {
            return false;
        }
    }
    return true;
}

/* Pixels i0..i0+SL_BLK-1 of a vector layout (fx_std): x, modulation and status written,
 * the counts and the direction check added to t; prev, xp, kp carry the row's last pixel
 * (as fx_tally). L (the lowest Gray bit), rsh (the residual's shift, -1: multiply), p
 * (the period is 2^p blocks) and c32 (32-bit Gray words) are constants where the
 * caller can make them so. */
/* 4 pixels' reference (white - black) and Gray code words from i as int32 lanes */
SL_INLINE sl_v4 fx_vref(const sl_fin *f, size_t i)
{
    sl_h4 h;
    __builtin_memcpy(&h, f->ref + i, 8);
    return __builtin_convertvector(h, sl_v4);
}

SL_INLINE sl_v4 fx_vcode(const sl_fin *f, size_t i, bool c32)
{
    sl_v4 w;
    if (c32) {
        __builtin_memcpy(&w, f->code32 + i, 16); /* < 2^31 */
        return w;
    }
    sl_h4 h;
    __builtin_memcpy(&h, f->code16 + i, 8);
    return __builtin_convertvector(h, sl_v4);
}

SL_INLINE void fx_block_std_k(const sl_fin *f, size_t i0, int32_t *restrict xo,
                              uint16_t *restrict mo, uint8_t *restrict so, sl_tally *t,
                              bool *prev, int32_t *xp, uint32_t *kp, const int L, const int rsh,
                              const int p, const bool c32, const bool three, const bool gen)
{
    const int64_t pq = f->period_q16; /* gen: any period (else P = 2^e below) */
    /* fx_atan2 in three steps, the same arithmetic: the octant reduction and the
     * division in vectors, the tables in scalar code, the octant's reconstruction in
     * vectors (in the main loop) */
    uint32_t ap[2 * SL_BLK], tq[SL_BLK], mg[SL_BLK], am[SL_BLK];
    int32_t hi[SL_BLK], oct[SL_BLK], num[SL_BLK], den[SL_BLK];
    /* 3-step: fx_sums' scale, C = C' 2^(q-1), S = S' ws[1] (|C|, |S| < 2^31, sl.c's q) */
    const int32_t wc3 = three ? (int32_t)1 << (f->seq[0].q - 1) : 1, ws3 = three ? f->seq[0].ws[1] : 1;
    for (int i = 0; i < SL_BLK; i += 4) {
        sl_s4 cq, sq;
        __builtin_memcpy(&cq, f->c16 + i0 + (size_t)i, 8);
        __builtin_memcpy(&sq, f->s16 + i0 + (size_t)i, 8);
        sl_v4 cx = __builtin_convertvector(cq, sl_v4), sy = __builtin_convertvector(sq, sl_v4);
        if (three) {
            cx *= wc3;
            sy *= ws3;
        }
        fx_vat_reduce(cx, sy, i, hi, oct, num, den, three);
    }
    /* t = ((lo << 16) + hi / 2) / hi by IEEE double division, 2 lanes at a time: the
     * numerator (< 2^31) and hi (< 2^15) are exact, the rounded quotient (< 2^17) is
     * within 2^-36 of the exact one, and a quotient that is not an integer lies at
     * least 1/hi > 2^-15 below the next integer, so truncation gives the integer
     * quotient bit for bit (hi = 0: lo = 0, divided by 1) */
    fx_vat_divide(num, den, hi, tq, three);
    /* the tables' entries, the only scalar part: the atan's pair (idx, idx + 1) in one
     * 8-byte load, where idx = min(t >> 8, 255) (t = 65536 interpolates to the last
     * entry with a fraction of 256, the same value); the interpolation and the
     * magnitude's product in vectors below */
    for (int i = 0; i < SL_BLK; i++) {
        const uint32_t tt = tq[i];
        __builtin_memcpy(ap + 2 * i, sl_atan_tab + ((tt >> 8) - (tt >> 16)), 8);
        mg[i] = sl_mag_tab[(tt + 128u) >> 8];
        if (three) {
            /* fx_pixel's |C + iS| and amplitude in 64 bits (hi = 0: 0); above 2^30 (no
             * 13-bit input reaches it) it is held there, where every check is decided */
            const uint64_t cs = ((uint64_t)(uint32_t)hi[i] * mg[i] + 16384u) >> 15;
            const uint64_t a = (cs * f->mod_scale_q32 + 0x80000000u) >> 32;
            am[i] = a > (1u << 30) ? 1u << 30 : (uint32_t)a;
        }
    }
    const int e = L + 16 + p; /* P = 2^e in Q16.16 */
    const int32_t P = (int32_t)1 << e, half = P >> 1, gm = (int32_t)f->gmask;
    const int32_t minc = (int32_t)f->min_contrast, minm = (int32_t)f->min_modulation;
    const int32_t res = (int32_t)f->residual_q8, slack = 2 * minm; /* N min_mod / 2 */
    const int32_t cmid = (int32_t)((((1u << L) - 1u) << 15));
    const int32_t xhi = (f->proj_width << 16) - 32768;
    const int32_t last = ((int32_t)1 << (L + f->gray_bits)) - 1;
    const uint32_t rnd = 1u << (31 - e);
    /* x, Gray block and status of each pixel, behind the row's previous pixel */
    int32_t xs[SL_BLK + 4], ks[SL_BLK + 4], ss[SL_BLK + 4];
    xs[3] = *xp;
    ks[3] = (int32_t)*kp;
    ss[3] = *prev ? PDE_SL_VALID : PDE_SL_SHADOW;
    sl_v4 pending = {0}, m_lo = {0}, dark = {0};
    for (int i = 0; i < SL_BLK; i += 4) {
        sl_s4 q;
        const sl_v4 ref = fx_vref(f, i0 + (size_t)i), w = fx_vcode(f, i0 + (size_t)i, c32);
        sl_v4 r = {0};
        if (!three) {
            __builtin_memcpy(&q, f->r16 + i0 + (size_t)i, 8);
            r = __builtin_convertvector(q, sl_v4);
        }
        sl_u4 mv;
        sl_v4 hv, o;
        __builtin_memcpy(&mv, mg + i, 16);
        __builtin_memcpy(&hv, hi + i, 16);
        __builtin_memcpy(&o, oct + i, 16);
        /* fx_atan2's angle and magnitude */
        const sl_v4 zero = (o << 28) >> 31;
        const sl_v4 a = fx_vat_angle(tq, ap, oct, i);
        const sl_u4 au = (sl_u4)a;
        sl_v4 csv = (sl_v4)(((sl_u4)hv * mv + 16384u) >> 15);
        csv &= ~zero;
        const int wsh = c32 ? SL_C32_WS : SL_C16_WS, fsh = c32 ? SL_C32_FLAG : SL_C16_FLAG;
        const sl_v4 g = w & gm, weak = (w >> wsh) & gm, flag = (w >> fsh) & 1;
        sl_v4 amp = (csv + 1) >> 1, c6 = {0};
        if (three) {
            __builtin_memcpy(&amp, am + i, 16); /* odd N: no residual */
        } else {
            const sl_v4 ra = sel(r < 0, -r, r);
            const sl_v4 rhs = rsh >= 0 ? csv >> rsh : (csv * res) >> 8;
            c6 = ra > rhs + slack;
        }
        const sl_v4 c1 = ref == 0xFFFF, c2 = ref < minc, c3 = flag != 0, c4 = amp < minm;
        const sl_v4 c5 = amp > (ref >> 1) + (ref >> 3) + minc;
        /* the phase in Q16.16 px, the Gray block, the period nearest to its centre */
        sl_v4 x = (sl_v4)(((sl_u4)a + rnd) >> (32 - e)) - 32768;
        sl_v4 k = g;
        k ^= k >> 1;
        k ^= k >> 2;
        k ^= k >> 4;
        if (c32) {
            k ^= k >> 8;
        }
        const sl_v4 centre = (k << (L + 16)) + cmid;
        if (gen) {
            /* any period: fx_pixel's 64-bit position and unwrapping, two lanes at a time */
            for (int j = 0; j < 4; j += 2) {
                const sl_q2 a2 = {au[j], au[j + 1]}, cq = {centre[j], centre[j + 1]};
                const sl_q2 x0 = (sl_q2)(((sl_uq2)a2 * (uint64_t)pq + 0x80000000u) >> 32) - 32768;
                const sl_q2 n2 = ((cq - x0) * f->inv_period_q48 + ((int64_t)1 << 47)) >> 48;
                const sl_q2 x2 = x0 + n2 * pq;
                x[j] = (int32_t)x2[0];
                x[j + 1] = (int32_t)x2[1];
            }
        } else {
            x += (k >> p) << e;
            const sl_v4 d = x - centre;
            x -= (d > half) & P;
            x += (d <= -half) & P;
        }
        sl_v4 col = (x + 32768) >> 16;
        col &= ~(col < 0);
        col = sel(col > last, splat(last), col);
        const sl_v4 expect = ((col >> L) ^ (col >> (L + 1))) & gm;
        const sl_v4 need = ((expect ^ g) | weak) != 0;
        const sl_v4 outside = (x < -32768) | (x >= xhi);
        /* the first failed check (need: the Gray bits get the scalar check below) */
        sl_v4 st = outside & PDE_SL_OUTSIDE;
        st = sel(need, splat(SL_PENDING), st);
        st = sel(c5 | c6, splat(PDE_SL_INCONSISTENT), st);
        st = sel(c4, splat(PDE_SL_SHADOW), st);
        st = sel(c3, splat(PDE_SL_INCONSISTENT), st);
        st = sel(c2, splat(PDE_SL_SHADOW), st);
        st = sel(c1, splat(PDE_SL_SATURATED), st);
        pending |= st == SL_PENDING;
        dark -= c2; /* the shadow by white - black; the rest of the shadow is by modulation */
        const sl_v4 mod = sel(c1 | c2 | c3, sel(c1, (sl_v4){0}, ref >> 1), amp);
        __builtin_memcpy(xs + 4 + i, &x, 16);
        __builtin_memcpy(ks + 4 + i, &k, 16);
        __builtin_memcpy(ss + 4 + i, &st, 16);
        if (three) {
            /* up to 2^30: held at 65535 as fx_row does */
            const sl_h4 mq = __builtin_convertvector(sel(mod > 65535, splat(65535), mod), sl_h4);
            __builtin_memcpy(mo + i, &mq, 8);
        } else if (i % 8 == 0) {
            m_lo = mod;
        } else {
            const sl_v8 m16 = narrow16(m_lo, mod);
            __builtin_memcpy(mo + i - 4, &m16, 16);
        }
    }
    if ((pending[0] | pending[1] | pending[2] | pending[3]) != 0) {
        for (int i = 0; i < SL_BLK; i++) {
            if (ss[4 + i] == SL_PENDING) {
                const uint32_t w = c32 ? f->code32[i0 + (size_t)i] : f->code16[i0 + (size_t)i];
                const int wsh = c32 ? SL_C32_WS : SL_C16_WS;
                int st = sl_check_bits(f, w & f->gmask, (w >> wsh) & f->gmask, xs[4 + i]);
                if (st == PDE_SL_VALID && !sl_inside(f, xs[4 + i])) {
                    st = PDE_SL_OUTSIDE;
                }
                t->n_amb_lit += st == PDE_SL_AMBIGUOUS && sl_amb_counts(f, i0 + (size_t)i, mo[i]);
                ss[4 + i] = st;
            }
        }
    }
    const uint32_t shadow = fx_block_out(xs, ks, ss, xo, so, t, prev, xp, kp);
    t->n_lowmod += shadow - (uint32_t)(dark[0] + dark[1] + dark[2] + dark[3]);
}

/* fx_block_std_k with the constants of the standard set (L = 4, residual 1/4, P = 2
 * blocks) and of opencv46 (L = 0, P = 16 blocks, 32-bit words) folded in */
static void fx_block_std(const sl_fin *f, size_t i0, int32_t *restrict xo, uint16_t *restrict mo,
                         uint8_t *restrict so, sl_tally *t, bool *prev, int32_t *xp, uint32_t *kp)
{
    const int32_t res = (int32_t)f->residual_q8;
    const bool pow2 = (res & (res - 1)) == 0 && res <= 256 && res > 0;
    const int rsh = pow2 ? 8 - __builtin_ctz((unsigned)res) : -1;
    const int p = fx_period_shift(f);
    const bool c32 = f->code16 == NULL;
    const bool gen = p == 0;
    if (f->steps == 3) {
        fx_block_std_k(f, i0, xo, mo, so, t, prev, xp, kp, f->low_bit, 0, p, c32, true, gen);
    } else if (f->low_bit == 4 && rsh == 2 && p == 1 && !c32) {
        fx_block_std_k(f, i0, xo, mo, so, t, prev, xp, kp, 4, 2, 1, false, false, false);
    } else if (f->low_bit == 0 && rsh == 2 && p == 4 && c32) {
        fx_block_std_k(f, i0, xo, mo, so, t, prev, xp, kp, 0, 2, 4, true, false, false);
    } else if (c32) {
        fx_block_std_k(f, i0, xo, mo, so, t, prev, xp, kp, f->low_bit, rsh, p, true, false, gen);
    } else {
        fx_block_std_k(f, i0, xo, mo, so, t, prev, xp, kp, f->low_bit, rsh, p, false, false, gen);
    }
}

/* Gray alone (no phase) in vectors: pairs or singles, 16- or 32-bit words, any lowest
 * bit L, with L + gray_bits <= 14 and thresholds below 2^14. */
static bool fx_gray_vec(const sl_fin *f)
{
    return f->has_gray && !f->has_phase && f->low_bit + f->gray_bits <= 14 &&
           f->proj_width < 16384 && f->min_contrast < 16384u;
}

/* Pixels i0..i0+SL_BLK-1 of a Gray-alone layout (fx_gray_vec), fx_pixel's and fx_row's
 * arithmetic bit for bit: a pixel without weak bits is decoded at the finest level in
 * vectors (sl_gray_level's j = 0, where no fallback is counted); one with weak bits
 * goes through sl_gray_level itself. The level bytes (lo, may be NULL), the level
 * histogram, the order check (ord carried as in sl_order_update) and the direction
 * check in vectors through the arrays shifted by one. */
static void fx_block_gray(const sl_fin *f, size_t i0, int32_t *restrict xo, uint16_t *restrict mo,
                          uint8_t *restrict so, uint8_t *restrict lo, sl_tally *t, bool *prev,
                          int32_t *xp, uint32_t *kp, sl_order *ord)
{
    const bool c32 = f->code16 == NULL;
    const int L = f->low_bit, wsh = c32 ? SL_C32_WS : SL_C16_WS, fsh = c32 ? SL_C32_FLAG : SL_C16_FLAG;
    const int32_t gm = (int32_t)f->gmask, minc = (int32_t)f->min_contrast;
    const int32_t cmid = (int32_t)(((1u << L) - 1u) << 15);
    const int32_t xhi = (f->proj_width << 16) - 32768;
    /* x, block, status, level and the order check's good light, behind the previous pixel */
    int32_t xs[SL_BLK + 4], ks[SL_BLK + 4], ss[SL_BLK + 4], ls[SL_BLK + 4], gs[SL_BLK + 4];
    xs[3] = *xp;
    ks[3] = (int32_t)*kp;
    ss[3] = *prev ? PDE_SL_VALID : PDE_SL_SHADOW;
    /* the order check's carry: its block and level, and whether it counts */
    sl_v4 pending = {0};
    for (int i = 0; i < SL_BLK; i += 4) {
        const sl_v4 ref = fx_vref(f, i0 + (size_t)i), w = fx_vcode(f, i0 + (size_t)i, c32);
        const sl_v4 g = w & gm, weak = (w >> wsh) & gm, flag = (w >> fsh) & 1;
        sl_v4 k = g;
        k ^= k >> 1;
        k ^= k >> 2;
        k ^= k >> 4;
        k ^= k >> 8;
        const sl_v4 x = (k << (L + 16)) + cmid;
        const sl_v4 c1 = ref == 0xFFFF, c2 = ref < minc, c3 = flag != 0;
        const sl_v4 outside = (x < -32768) | (x >= xhi);
        sl_v4 st = outside & PDE_SL_OUTSIDE;
        st = sel(weak != 0, splat(SL_PENDING), st);
        st = sel(c3, splat(PDE_SL_INCONSISTENT), st);
        st = sel(c2, splat(PDE_SL_SHADOW), st);
        st = sel(c1, splat(PDE_SL_SATURATED), st);
        pending |= st == SL_PENDING;
        const sl_v4 mod = sel(c1, (sl_v4){0}, ref >> 1);
        const sl_v4 good = ~c1 & (ref >= 4 * minc);
        __builtin_memcpy(xs + 4 + i, &x, 16);
        __builtin_memcpy(ks + 4 + i, &k, 16);
        __builtin_memcpy(ss + 4 + i, &st, 16);
        __builtin_memcpy(gs + 4 + i, &good, 16);
        const sl_v4 lv = splat(L);
        __builtin_memcpy(ls + 4 + i, &lv, 16);
        sl_h4 m4 = __builtin_convertvector(mod, sl_h4);
        __builtin_memcpy(mo + i, &m4, 8);
    }
    uint32_t moved = 0; /* valid pixels decoded at a coarser level than L */
    if ((pending[0] | pending[1] | pending[2] | pending[3]) != 0) {
        for (int i = 0; i < SL_BLK; i++) {
            if (ss[4 + i] == SL_PENDING) {
                const size_t j = i0 + (size_t)i;
                uint32_t g, weak;
                bool flag;
                sl_code_of(f, j, &g, &weak, &flag);
                int32_t x = 0;
                int lv = L;
                int st = sl_gray_level(f, g, weak, &x, &lv);
                if (st == PDE_SL_VALID && !sl_inside(f, x)) {
                    st = PDE_SL_OUTSIDE;
                }
                if (st == PDE_SL_VALID) {
                    xs[4 + i] = x;
                    ks[4 + i] = ks[4 + i] >> (lv - L);
                    ls[4 + i] = lv;
                    if (lv != L) {
                        t->n_level[lv & 15]++;
                        moved++;
                        t->n_amb_lit += sl_fallback_counts(f, j, lv);
                    }
                }
                t->n_amb_lit += st == PDE_SL_AMBIGUOUS && sl_amb_counts(f, j, mo[i]);
                ss[4 + i] = st;
            }
        }
    }
    /* the order check (sl_order_update) and the level bytes */
    gs[3] = ord->prev ? -1 : 0;
    ls[3] = ord->level;
    const int32_t k3 = ks[3];
    ks[3] = (int32_t)ord->k;
    for (int i = 0; i < SL_BLK; i += 4) {
        sl_v4 g, s;
        __builtin_memcpy(&g, gs + 4 + i, 16);
        __builtin_memcpy(&s, ss + 4 + i, 16);
        g &= s == PDE_SL_VALID;
        __builtin_memcpy(gs + 4 + i, &g, 16);
    }
    sl_v4 d2 = {0}, n2 = {0}, j0 = {0}, j1 = {0};
    for (int i = 0; i < SL_BLK; i += 4) {
        sl_v4 k, kq, l, lq, g, gq, s;
        __builtin_memcpy(&k, ks + 4 + i, 16);
        __builtin_memcpy(&kq, ks + 3 + i, 16);
        __builtin_memcpy(&l, ls + 4 + i, 16);
        __builtin_memcpy(&lq, ls + 3 + i, 16);
        __builtin_memcpy(&g, gs + 4 + i, 16);
        __builtin_memcpy(&gq, gs + 3 + i, 16);
        __builtin_memcpy(&s, ss + 4 + i, 16);
        const sl_v4 va = s == PDE_SL_VALID;
        const sl_v4 c = g & gq & (l == lq) & (k != kq);
        d2 += c & ((k < kq) - (k > kq));
        n2 -= c;
        j0 -= c & (k >= kq + 3);
        j1 -= c & (kq >= k + 3);
        if (lo != NULL) {
            const sl_v4 lb = l & va;
            for (int h2 = 0; h2 < 4; h2++) {
                lo[i + h2] = (uint8_t)lb[h2];
            }
        }
    }
    ord->prev = gs[3 + SL_BLK] != 0;
    ord->level = ls[3 + SL_BLK];
    ord->k = (uint32_t)ks[3 + SL_BLK];
    ks[3] = k3;
    t->dir2 += d2[0] + d2[1] + d2[2] + d2[3];
    t->n2 += (uint32_t)(n2[0] + n2[1] + n2[2] + n2[3]);
    t->n_jump[0] += (uint32_t)(j0[0] + j0[1] + j0[2] + j0[3]);
    t->n_jump[1] += (uint32_t)(j1[0] + j1[1] + j1[2] + j1[3]);
    const uint32_t n0 = t->counts[PDE_SL_VALID];
    (void)fx_block_out(xs, ks, ss, xo, so, t, prev, xp, kp);
    t->n_level[L & 15] += t->counts[PDE_SL_VALID] - n0 - moved;
}
#endif

SL_INLINE void fx_row(const sl_fin *f, size_t i0, size_t i1, int32_t *restrict x_q16,
                      uint16_t *restrict modulation, uint8_t *restrict status,
                      uint8_t *restrict level, sl_tally *t, const bool vec, const bool has_gray,
                      const bool has_phase, const bool compact, const bool even, const bool c16)
{
    bool prev = false;
    int32_t xp = 0;
    uint32_t kp = 0;
    sl_order ord = {false, 0, 0};
    size_t i = i0;
    (void)vec;
    /* temporal sets: each block's angles in vectors first (fx_vat_seqs) */
    const uint32_t *pa = NULL, *pc = NULL;
#if SL_SIMD
    size_t pend = i0;
    uint32_t ta[3 * SL_BLK], tc[3 * SL_BLK];
    uint8_t bs[SL_BLK]; /* such a block's status, x and k, tallied at its end */
    int32_t bx[SL_BLK];
    uint32_t bk[SL_BLK];
    const bool tvec = vec && has_phase && f->nstage > 1;
    if (vec && !tvec) {
        uint16_t m[SL_BLK];
        uint8_t st[SL_BLK];
        for (; i + SL_BLK <= i1; i += SL_BLK) {
            if (!has_phase) {
                fx_block_gray(f, i, x_q16 + i, modulation != NULL ? modulation + i : m,
                              status != NULL ? status + i : st, level != NULL ? level + i : NULL,
                              t, &prev, &xp, &kp, &ord);
                continue;
            }
            fx_block_std(f, i, x_q16 + i, modulation != NULL ? modulation + i : m,
                         status != NULL ? status + i : st, t, &prev, &xp, &kp);
            if (level != NULL) {
                pde_memset(level + i, 0, SL_BLK);
            }
        }
    }
#endif
    for (; i < i1; i++) {
#if SL_SIMD
        if (tvec) {
            if (i == pend && i + SL_BLK <= i1) {
                fx_vat_seqs(f, i, ta, tc);
                pend = i + SL_BLK;
            }
            pa = i < pend ? ta + (i + SL_BLK - pend) : NULL;
            pc = i < pend ? tc + (i + SL_BLK - pend) : NULL;
        }
#endif
        int32_t x = PDE_SL_X_INVALID;
        uint32_t m, k = 0;
        int lv = 0;
        int st = fx_pixel(f, i, &x, &m, &k, &lv, has_gray, has_phase, compact, even, c16, pa, pc);
        bool ok = st == PDE_SL_VALID;
        x_q16[i] = ok ? x : PDE_SL_X_INVALID;
        if (modulation != NULL) {
            modulation[i] = (uint16_t)(m > 65535u ? 65535u : m);
        }
        if (status != NULL) {
            status[i] = (uint8_t)st;
        }
        if (level != NULL) {
            level[i] = (uint8_t)(ok ? lv : 0);
        }
        if (has_gray && !has_phase && ok) {
            t->n_level[lv & 15]++;
            t->n_amb_lit += sl_fallback_counts(f, i, lv);
        }
        if (has_phase && st == PDE_SL_SHADOW && f->ref[i] != SL_REF_SAT &&
            f->ref[i] >= f->min_contrast) {
            t->n_lowmod++;
        }
        t->n_amb_lit += st == PDE_SL_AMBIGUOUS && sl_amb_counts(f, i, m);
        if (!has_phase || f->nstage > 1) {
            sl_order_update(f, t, &ord, i, ok, lv, k);
        }
        uint8_t s8 = (uint8_t)st;
#if SL_SIMD
        if (pa != NULL) {
            const size_t j = i + SL_BLK - pend;
            bs[j] = s8;
            bx[j] = x;
            bk[j] = k;
            if (i + 1 == pend) {
                fx_tally(t, bs, bx, bk, SL_BLK, &prev, &xp, &kp);
            }
            continue;
        }
#endif
        fx_tally(t, &s8, &x, &k, 1, &prev, &xp, &kp);
    }
}

/* rows y0..y1-1, their tallies added to *t */
static void fx_finish_band(const pde_sl_decoder *d, int y0, int y1, int32_t *restrict x_q16,
                           uint16_t *restrict modulation, uint8_t *restrict status,
                           uint8_t *restrict level, sl_tally *t);

/* rows y0..y1-1 */
static void fx_finish_rows(pde_sl_decoder *d, int y0, int y1, int32_t *restrict x_q16,
                           uint16_t *restrict modulation, uint8_t *restrict status,
                           uint8_t *restrict level)
{
    sl_tally t;
    sl_tally_clear(&t);
    fx_finish_band(d, y0, y1, x_q16, modulation, status, level, &t);
    sl_tally_add(d, &t);
}

static void fx_finish_band(const pde_sl_decoder *d, int y0, int y1, int32_t *restrict x_q16,
                           uint16_t *restrict modulation, uint8_t *restrict status,
                           uint8_t *restrict level, sl_tally *t)
{
    const sl_fin fin = sl_fin_of(d);
    const size_t w = (size_t)d->width;
    /* the standard set's layout gets its own instance of the loop */
    const bool standard = fin.has_gray && fin.has_phase && fin.compact && fin.even &&
                          fin.code16 != NULL;
#if SL_SIMD
    const bool vec = !d->scalar && (fx_std(&fin) || fx_gray_vec(&fin) || fx_temporal_vec(&fin));
#else
    const bool vec = false;
#endif
    for (size_t y = (size_t)y0; y < (size_t)y1; y++) {
        if (standard) {
            fx_row(&fin, y * w, y * w + w, x_q16, modulation, status, level, t, vec, true, true,
                   true, true, true);
        } else {
            fx_row(&fin, y * w, y * w + w, x_q16, modulation, status, level, t, vec,
                   fin.has_gray, fin.has_phase, fin.compact, fin.even, fin.code16 != NULL);
        }
    }
}

int pde_sl_fx_finish_levels(pde_sl_decoder *dec, int32_t *x_q16, uint16_t *modulation,
                            uint8_t *status, uint8_t *level)
{
    if (dec == NULL || x_q16 == NULL) {
        return PDE_EINVAL;
    }
    if (dec->next != dec->count) {
        return PDE_EORDER;
    }
    sl_counts_clear(dec);
    fx_finish_rows(dec, 0, dec->height, x_q16, modulation, status, level);
    dec->degenerate = pde_sl__degenerate(dec);
    return sl_verdict(dec);
}

int pde_sl_fx_finish(pde_sl_decoder *dec, int32_t *x_q16, uint16_t *modulation, uint8_t *status)
{
    return pde_sl_fx_finish_levels(dec, x_q16, modulation, status, NULL);
}

int pde_sl_fx_decode(pde_sl_decoder *dec, const pde_sl_frame *frames, const pde_pattern *patterns,
                     int count, int32_t *x_q16, uint16_t *modulation, uint8_t *status)
{
    if (dec == NULL || x_q16 == NULL) {
        return PDE_EINVAL;
    }
    int err = check_all(dec, frames, patterns, count);
    if (err) {
        return err;
    }
    if (dec->next + count != dec->count) {
        return PDE_EORDER;
    }
    sl_counts_clear(dec);
    const int band = band_rows(dec);
    for (int y0 = 0; y0 < dec->height; y0 += band) {
        int y1 = y0 + band < dec->height ? y0 + band : dec->height;
        for (int i = 0; i < count; i++) {
            feed_rows(dec, dec->next + i, &frames[i], y0, y1);
        }
        fx_finish_rows(dec, y0, y1, x_q16, modulation, status, NULL);
    }
    dec->next += count;
    dec->degenerate = pde_sl__degenerate(dec);
    return sl_verdict(dec);
}

/* ---- bands ------------------------------------------------------------------------------ */

int pde_sl_band_init(const pde_sl_decoder *dec, int index, int nbands, pde_sl_band *band)
{
    if (dec == NULL || band == NULL || nbands < 1 || nbands > dec->height || index < 0 ||
        index >= nbands) {
        return PDE_EINVAL;
    }
    pde_memset(band, 0, sizeof *band);
    band->index = index;
    band->nbands = nbands;
    band->y0 = (int)((int64_t)index * dec->height / nbands);
    band->y1 = (int)((int64_t)(index + 1) * dec->height / nbands);
    return 0;
}

int pde_sl_band_feed(const pde_sl_decoder *dec, pde_sl_band *band, const pde_sl_frame *frame,
                     const pde_pattern *pattern)
{
    if (dec == NULL || band == NULL) {
        return PDE_EINVAL;
    }
    const int k = dec->next + band->next;
    int err = check_pattern(dec, k, pattern);
    if (err) {
        return err;
    }
    err = check_frame_k(dec, k, frame);
    if (err) {
        return err;
    }
    feed_rows(dec, k, frame, band->y0, band->y1);
    band->next++;
    return 0;
}

int pde_sl_band_fx_finish(const pde_sl_decoder *dec, pde_sl_band *band, int32_t *x_q16,
                          uint16_t *modulation, uint8_t *status, uint8_t *level)
{
    if (dec == NULL || band == NULL || x_q16 == NULL) {
        return PDE_EINVAL;
    }
    if (dec->next + band->next != dec->count) {
        return PDE_EORDER;
    }
    sl_tally_clear(&band->tally);
    fx_finish_band(dec, band->y0, band->y1, x_q16, modulation, status, level, &band->tally);
    band->finished = 1;
    return 0;
}

int pde_sl_band_merge(pde_sl_decoder *dec, const pde_sl_band *bands, int nbands)
{
    if (dec == NULL || bands == NULL || nbands < 1) {
        return PDE_EINVAL;
    }
    for (int i = 0; i < nbands; i++) {
        const pde_sl_band *b = &bands[i];
        if (!b->finished || b->index != i || b->nbands != nbands ||
            b->y0 != (i == 0 ? 0 : bands[i - 1].y1) || (i == nbands - 1 && b->y1 != dec->height) ||
            dec->next + b->next != dec->count) {
            return PDE_EINVAL;
        }
    }
    dec->next = dec->count;
    sl_counts_clear(dec);
    for (int i = 0; i < nbands; i++) {
        sl_tally_add(dec, &bands[i].tally);
    }
    dec->degenerate = pde_sl__degenerate(dec);
    return sl_verdict(dec);
}
