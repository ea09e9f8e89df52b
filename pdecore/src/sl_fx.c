/*
 * Structured-light decoder, integer path: the streaming feed (frames read in place, a
 * few bytes of state per pixel) and the fixed-point finish (table atan2, Q16.16
 * positions). No floating point at all: the Cortex-M0+ object is checked for soft-float
 * calls by `make check-symbols`.
 *
 * The feed works on blocks of SL_BLK pixels of one row: unpack the block into a small
 * array (the only copy, in L1), then run the frame's operation over it, in loops of a
 * constant trip count with restrict pointers so that the compiler can vectorise them.
 */
#include "pdecore/sl.h"
#include "sl_internal.h"
#include "sl_tables.h"

#define SL_BLK 64
/* the block kernels are inlined where the trip count is the constant SL_BLK */
#define SL_INLINE static inline __attribute__((always_inline))
/* feed_all / fx_decode: rows per band so that a band's state is about this size */
#define SL_BAND_BYTES (160u * 1024u)

/* ---- integer atan2 ---------------------------------------------------------------- */

static inline uint32_t fx_atan2(int32_t y, int32_t x, uint32_t *amp)
{
    uint32_t ax = x < 0 ? 0u - (uint32_t)x : (uint32_t)x;
    uint32_t ay = y < 0 ? 0u - (uint32_t)y : (uint32_t)y;
    bool swap = ay > ax;
    uint32_t hi = swap ? ay : ax, lo = swap ? ax : ay;
    if (hi == 0u) {
        *amp = 0u;
        return 0u;
    }
    /* bring hi into [2^15, 2^16): exact upwards, rounded downwards */
    uint32_t h = hi, l = lo;
    int s = __builtin_clz(hi) - 16;
    if (s > 0) {
        h <<= s;
        l <<= s;
    } else if (s < 0) {
        unsigned r = (unsigned)-s;
        h = (hi + (1u << (r - 1u))) >> r;
        l = (lo + (1u << (r - 1u))) >> r;
        if (h > 65535u) { /* rounding carried into bit 16 */
            h >>= 1;
            l >>= 1;
        }
    }
    uint32_t t = ((l << 16) + h / 2u) / h; /* lo / hi in Q16, 0..65536 */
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

/* ---- unpacking a block of one row ----------------------------------------------------- */

SL_INLINE void unpack(const pde_sl_frame *f, int y, int x0, int n, uint16_t *restrict v,
                          uint16_t mask)
{
    const uint8_t *row = f->data + (size_t)y * (size_t)f->stride;
    switch (f->format) {
    case PDE_SL_Y8: {
        const uint8_t *p = row + x0;
        for (int i = 0; i < n; i++) {
            v[i] = p[i];
        }
        break;
    }
    case PDE_SL_Y16: {
        const uint8_t *p = row + 2 * x0;
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
        pde_memcpy(v, p, 2u * (size_t)n);
        for (int i = 0; i < n; i++) {
            v[i] &= mask;
        }
#else
        for (int i = 0; i < n; i++) {
            v[i] = (uint16_t)((p[2 * i] | p[2 * i + 1] << 8) & mask);
        }
#endif
        break;
    }
    case PDE_SL_Y10P: {
        const uint8_t *p = row + (x0 / 4) * 5;
        for (int i = 0; i < n; i += 4, p += 5) {
            unsigned lo = p[4];
            v[i] = (uint16_t)(p[0] << 2 | (lo & 3u));
            v[i + 1] = (uint16_t)(p[1] << 2 | ((lo >> 2) & 3u));
            v[i + 2] = (uint16_t)(p[2] << 2 | ((lo >> 4) & 3u));
            v[i + 3] = (uint16_t)(p[3] << 2 | (lo >> 6));
        }
        break;
    }
    case PDE_SL_Y12P: {
        const uint8_t *p = row + (x0 / 2) * 3;
        for (int i = 0; i < n; i += 2, p += 3) {
            unsigned lo = p[2];
            v[i] = (uint16_t)(p[0] << 4 | (lo & 15u));
            v[i + 1] = (uint16_t)(p[1] << 4 | (lo >> 4));
        }
        break;
    }
    default:
        break;
    }
}

/* ---- per-frame operations on one block ------------------------------------------------ */

/* A Gray comparison, its parameters hoisted out of the loops: the signed contrast is
 * sgn (v - other) (positive: bit set), the bit is weak below ref >> wsh, and the pixel is
 * inconsistent above (ref >> o1) + (ref >> o2) + slack (a pair's contrast cannot exceed
 * white - black, a single pattern's half of it). */
typedef struct sl_gray_op {
    int32_t sgn, slack;
    unsigned j, wsh, o1, o2;
    bool first;
} sl_gray_op;

static void gray_op_of(const pde_sl_decoder *d, int k, sl_gray_op *g)
{
    const uint8_t fl = d->first[k];
    const bool single = d->op[k] == SL_OP_SINGLE;
    g->sgn = !single && (fl & SL_F_POS_FIRST) != 0u ? -1 : 1;
    g->slack = d->min_contrast;
    g->j = d->arg[k];
    g->wsh = (unsigned)d->weak_shift + (single ? 1u : 0u);
    g->o1 = single ? 1u : 0u;
    g->o2 = single ? 3u : 2u;
    g->first = (fl & SL_F_CODE) != 0u;
}

SL_INLINE uint32_t gray_word(int32_t v, int32_t other, int32_t r, const sl_gray_op *g,
                             unsigned ws, unsigned flag)
{
    int32_t d = g->sgn * (v - other);
    int32_t ad = d < 0 ? -d : d;
    int32_t wl = r >> g->wsh, ol = (r >> g->o1) + (r >> g->o2) + g->slack;
    return (uint32_t)(d > 0) << g->j | (uint32_t)(ad < wl) << (g->j + ws) |
           (uint32_t)(ad > ol) << flag;
}

SL_INLINE void k_gray16(const uint16_t *restrict v, const uint16_t *restrict other,
                        const uint16_t *restrict ref, uint16_t *restrict code, int n,
                        const sl_gray_op *g)
{
    const sl_gray_op o = *g;
    if (o.first) {
        for (int i = 0; i < n; i++) {
            code[i] = (uint16_t)gray_word(v[i], other[i], ref[i], &o, SL_C16_WS, SL_C16_FLAG);
        }
    } else {
        for (int i = 0; i < n; i++) {
            code[i] = (uint16_t)(code[i] |
                                 gray_word(v[i], other[i], ref[i], &o, SL_C16_WS, SL_C16_FLAG));
        }
    }
}

SL_INLINE void k_gray32(const uint16_t *restrict v, const uint16_t *restrict other,
                        const uint16_t *restrict ref, uint32_t *restrict code, int n,
                        const sl_gray_op *g)
{
    const sl_gray_op o = *g;
    if (o.first) {
        for (int i = 0; i < n; i++) {
            code[i] = gray_word(v[i], other[i], ref[i], &o, SL_C32_WS, SL_C32_FLAG);
        }
    } else {
        for (int i = 0; i < n; i++) {
            code[i] |= gray_word(v[i], other[i], ref[i], &o, SL_C32_WS, SL_C32_FLAG);
        }
    }
}

/* compact 4-step phase: acc +-= v (C for even steps, S for odd), r +-= v */
SL_INLINE void k_phase16(const uint16_t *restrict v, int16_t *restrict acc, int16_t *restrict r,
                             int n, int sign, int rsign, bool first_acc, bool first_r, bool has_r)
{
    if (first_acc) {
        for (int i = 0; i < n; i++) {
            acc[i] = (int16_t)(sign * (int32_t)v[i]);
        }
    } else {
        for (int i = 0; i < n; i++) {
            acc[i] = (int16_t)(acc[i] + sign * (int32_t)v[i]);
        }
    }
    if (!has_r) {
        return;
    }
    if (first_r) {
        for (int i = 0; i < n; i++) {
            r[i] = (int16_t)(rsign * (int32_t)v[i]);
        }
    } else {
        for (int i = 0; i < n; i++) {
            r[i] = (int16_t)(r[i] + rsign * (int32_t)v[i]);
        }
    }
}

SL_INLINE void k_phase32(const uint16_t *restrict v, int32_t *restrict c, int32_t *restrict s,
                         int32_t *restrict r, int n, int32_t wc, int32_t ws, int32_t rs,
                         bool first)
{
    if (first) {
        for (int i = 0; i < n; i++) {
            c[i] = wc * (int32_t)v[i];
            s[i] = ws * (int32_t)v[i];
        }
    } else {
        for (int i = 0; i < n; i++) {
            c[i] += wc * (int32_t)v[i];
            s[i] += ws * (int32_t)v[i];
        }
    }
    if (r == NULL) {
        return;
    }
    if (first) {
        for (int i = 0; i < n; i++) {
            r[i] = rs * (int32_t)v[i];
        }
    } else {
        for (int i = 0; i < n; i++) {
            r[i] += rs * (int32_t)v[i];
        }
    }
}

/* One frame's operation over n pixels starting at state index base. */
SL_INLINE void apply(const pde_sl_decoder *d, int k, const uint16_t *restrict v, size_t base,
                         int n)
{
    const uint8_t op = d->op[k], fl = d->first[k];
    switch (op) {
    case SL_OP_REF_STORE: {
        uint16_t *restrict ref = d->ref + base;
        if (fl & SL_F_WHITE) {
            const uint32_t sat = (uint32_t)d->sat_level;
            for (int i = 0; i < n; i++) {
                ref[i] = v[i] >= sat ? (uint16_t)SL_REF_SAT : v[i];
            }
        } else {
            for (int i = 0; i < n; i++) {
                ref[i] = v[i];
            }
        }
        break;
    }
    case SL_OP_WHITE_SECOND:
    case SL_OP_BLACK_SECOND: {
        uint16_t *restrict ref = d->ref + base;
        uint16_t *restrict mid = d->mid != NULL ? d->mid + base : NULL;
        const uint32_t sat = (uint32_t)d->sat_level;
        if (op == SL_OP_WHITE_SECOND) {
            if (mid != NULL) {
                for (int i = 0; i < n; i++) {
                    mid[i] = (uint16_t)(((uint32_t)v[i] + ref[i] + 1u) >> 1);
                }
            }
            for (int i = 0; i < n; i++) {
                uint32_t w = v[i], b = ref[i];
                ref[i] = w >= sat ? (uint16_t)SL_REF_SAT : (uint16_t)(w > b ? w - b : 0u);
            }
        } else {
            if (mid != NULL) {
                for (int i = 0; i < n; i++) {
                    mid[i] = (uint16_t)(((uint32_t)v[i] + ref[i] + 1u) >> 1);
                }
            }
            for (int i = 0; i < n; i++) {
                uint32_t w = ref[i], b = v[i];
                ref[i] = w == SL_REF_SAT ? (uint16_t)SL_REF_SAT : (uint16_t)(w > b ? w - b : 0u);
            }
        }
        break;
    }
    case SL_OP_PAIR_FIRST: {
        uint16_t *restrict pend = d->pend + base;
        for (int i = 0; i < n; i++) {
            pend[i] = v[i];
        }
        break;
    }
    case SL_OP_PAIR_SECOND:
    case SL_OP_SINGLE: {
        sl_gray_op g;
        gray_op_of(d, k, &g);
        const uint16_t *other = (op == SL_OP_SINGLE ? d->mid : d->pend) + base;
        if (d->code16 != NULL) {
            k_gray16(v, other, d->ref + base, d->code16 + base, n, &g);
        } else {
            k_gray32(v, other, d->ref + base, d->code32 + base, n, &g);
        }
        break;
    }
    case SL_OP_PHASE: {
        const int s = d->arg[k];
        if (d->compact) {
            int16_t *acc = (s % 2 == 0 ? d->c16 : d->s16) + base;
            int sign = s < 2 ? 1 : -1, rsign = s % 2 == 0 ? 1 : -1;
            bool first_acc = (fl & (s % 2 == 0 ? SL_F_C : SL_F_S)) != 0u;
            k_phase16(v, acc, d->r16 + base, n, sign, rsign, first_acc, (fl & SL_F_R) != 0u, true);
        } else {
            int32_t rs = s % 2 == 0 ? 1 : -1;
            k_phase32(v, d->c32 + base, d->s32 + base, d->even ? d->r32 + base : NULL, n,
                      d->wc[s], d->ws[s], rs, (fl & SL_F_C) != 0u);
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
    const uint16_t mask = (uint16_t)((1u << d->bits) - 1u);
    const int w = d->width;
    uint16_t v[SL_BLK];
    for (int y = y0; y < y1; y++) {
        size_t base = (size_t)y * (size_t)w;
        int x0 = 0;
        for (; x0 + SL_BLK <= w; x0 += SL_BLK) {
            unpack(f, y, x0, SL_BLK, v, mask);
            apply(d, k, v, base + (size_t)x0, SL_BLK);
        }
        if (x0 < w) {
            unpack(f, y, x0, w - x0, v, mask);
            apply(d, k, v, base + (size_t)x0, w - x0);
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

int pde_sl_feed(pde_sl_decoder *dec, const pde_sl_frame *frame, const pde_pattern *pattern)
{
    if (dec == NULL) {
        return PDE_EINVAL;
    }
    int err = check_pattern(dec, dec->next, pattern);
    if (err) {
        return err;
    }
    err = check_frame(dec, frame);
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
        err = check_frame(d, &frames[i]);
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

static inline int fx_pixel(const pde_sl_decoder *d, size_t i, int32_t *x_out, uint32_t *mod_out,
                           uint32_t *k_out)
{
    uint32_t ref = d->ref[i], g = 0, weak = 0;
    bool flag = false;
    if (d->has_gray) {
        sl_code_of(d, i, &g, &weak, &flag);
    }
    *mod_out = ref == SL_REF_SAT ? 0u : ref / 2u;
    int st = sl_check_refs(d, ref, flag);
    if (st != PDE_SL_VALID) {
        return st;
    }
    int32_t x = 0;
    if (d->has_phase) {
        int32_t c, s, r = 0;
        if (d->compact) {
            c = d->c16[i];
            s = d->s16[i];
            if (d->even) {
                r = d->r16[i];
            }
        } else {
            c = d->c32[i];
            s = d->s32[i];
            if (d->even) {
                r = d->r32[i];
            }
        }
        uint32_t cs;
        uint32_t th = fx_atan2(s, c, &cs);
        uint32_t amp = (uint32_t)(((uint64_t)cs * d->mod_scale_q32 + 0x80000000u) >> 32);
        *mod_out = amp;
        st = sl_check_phase(d, ref, amp, cs, r < 0 ? 0u - (uint32_t)r : (uint32_t)r);
        if (st != PDE_SL_VALID) {
            return st;
        }
        x = (int32_t)(((uint64_t)th * (uint32_t)d->period_q16 + 0x80000000u) >> 32) - 32768;
    }
    uint32_t k = 0;
    if (d->has_gray) {
        k = sl_gray_to_binary(g);
        int32_t centre = sl_block_centre_q16(d, k);
        if (d->has_phase) {
            int64_t diff = (int64_t)centre - x;
            int64_t n = sl_floor_shift(diff * d->inv_period_q48 + ((int64_t)1 << 47), 48);
            x = (int32_t)(x + n * d->period_q16);
        } else {
            x = centre;
        }
        st = sl_check_bits(d, g, weak, x);
        if (st != PDE_SL_VALID) {
            return st;
        }
    }
    if (!sl_inside(d, x)) {
        return PDE_SL_OUTSIDE;
    }
    *x_out = x;
    *k_out = k;
    return PDE_SL_VALID;
}

/* rows y0..y1-1 */
static void fx_finish_rows(pde_sl_decoder *d, int y0, int y1, int32_t *x_q16, uint16_t *modulation,
                           uint8_t *status)
{
    const size_t w = (size_t)d->width;
    for (size_t y = (size_t)y0; y < (size_t)y1; y++) {
        bool prev = false;
        int32_t xp = 0;
        uint32_t kp = 0;
        for (size_t i = y * w; i < y * w + w; i++) {
            int32_t x = PDE_SL_X_INVALID;
            uint32_t m, k = 0;
            int st = fx_pixel(d, i, &x, &m, &k);
            x_q16[i] = st == PDE_SL_VALID ? x : PDE_SL_X_INVALID;
            if (modulation != NULL) {
                modulation[i] = (uint16_t)(m > 65535u ? 65535u : m);
            }
            if (status != NULL) {
                status[i] = (uint8_t)st;
            }
            d->counts[st]++;
            if (st == PDE_SL_VALID && prev) {
                sl_dir_update(d, xp, kp, x, k);
            }
            prev = st == PDE_SL_VALID;
            xp = x;
            kp = k;
        }
    }
}

int pde_sl_fx_finish(pde_sl_decoder *dec, int32_t *x_q16, uint16_t *modulation, uint8_t *status)
{
    if (dec == NULL || x_q16 == NULL) {
        return PDE_EINVAL;
    }
    if (dec->next != dec->count) {
        return PDE_EORDER;
    }
    sl_counts_clear(dec);
    fx_finish_rows(dec, 0, dec->height, x_q16, modulation, status);
    return sl_verdict(dec);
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
        fx_finish_rows(dec, y0, y1, x_q16, modulation, status);
    }
    dec->next += count;
    return sl_verdict(dec);
}
