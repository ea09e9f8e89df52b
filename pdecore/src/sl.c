/*
 * Structured-light decoder: the sequence plan (which sets and orders are decodable, the
 * state layout, the per-frame operations) and the pde_real reference finish. The
 * integer feed and finish are in sl_fx.c.
 */
#include "pdecore/sl.h"
#include "pdecore/pdmath.h"
#include "sl_internal.h"

const char *pde_sl_status_name(int status)
{
    switch (status) {
    case PDE_SL_VALID: return "valid";
    case PDE_SL_SHADOW: return "shadow";
    case PDE_SL_SATURATED: return "saturated";
    case PDE_SL_INCONSISTENT: return "inconsistent";
    case PDE_SL_AMBIGUOUS: return "ambiguous";
    case PDE_SL_MISMATCH: return "gray-phase mismatch";
    case PDE_SL_OUTSIDE: return "outside projector";
    default: return "unknown";
    }
}

size_t pde_sl_row_bytes(pde_sl_pixfmt format, int width)
{
    size_t w = width > 0 ? (size_t)width : 0u;
    switch (format) {
    case PDE_SL_Y8: return w;
    case PDE_SL_Y16: return 2u * w;
    case PDE_SL_Y10P: return (w * 5u + 3u) / 4u;
    case PDE_SL_Y12P: return (w * 3u + 1u) / 2u;
    case PDE_SL_YUYV: return 2u * w;
    default: return 0;
    }
}

/* What the plan finds out about a sequence, enough to size the state. */
typedef struct sl_summary {
    bool pairs, singles, gray, phase, compact, even;
    int gray_bits, steps;
} sl_summary;

/* Classifies the sequence, checks that it is decodable and streamable, and when d is
 * not NULL fills d's plan (everything but the state pointers). */
static int plan(const pde_sl_config *cfg, pde_sl_decoder *d, sl_summary *sum)
{
    if (cfg == NULL || cfg->patterns == NULL || cfg->count < 1 ||
        cfg->count > PDE_SL_MAX_FRAMES || cfg->width < 1 || cfg->width > 16384 ||
        cfg->height < 1 || cfg->height > 16384 || cfg->bit_depth < 8 || cfg->bit_depth > 16 ||
        cfg->proj_width < 1 || cfg->proj_width > 16384 || cfg->proj_height < 1 ||
        cfg->proj_height > 16384) {
        return PDE_EINVAL;
    }
    if (cfg->min_contrast < 0 || cfg->min_modulation < 0 || cfg->sat_level < 0 ||
        cfg->weak_shift < 0 || cfg->weak_shift > 8 || cfg->window_q4 < 0 ||
        cfg->strong_window_q4 < 0 || cfg->residual_q8 < 0 || cfg->max_bad_q8 < 0 || cfg->window_q4 > 65535 ||
        cfg->strong_window_q4 > 65535) {
        return PDE_EINVAL;
    }
    const pde_pattern *p = cfg->patterns;
    const int n = cfg->count;
    int white = -1, black = -1, pos[16], neg[16], step_at[64], first_gray = -1;
    int steps = 0;
    pde_real period = PDE_R(0);
    for (int b = 0; b < 16; b++) {
        pos[b] = neg[b] = -1;
    }
    for (int s = 0; s < 64; s++) {
        step_at[s] = -1;
    }
    for (int k = 0; k < n; k++) {
        int err = pde_pattern_check(&p[k], cfg->proj_width, cfg->proj_height);
        if (err) {
            return err;
        }
        switch (p[k].kind) {
        case PDE_PATTERN_WHITE:
        case PDE_PATTERN_BLACK: {
            int *at = p[k].kind == PDE_PATTERN_WHITE ? &white : &black;
            if (*at >= 0) {
                return PDE_EUNSUP;
            }
            *at = k;
            break;
        }
        case PDE_PATTERN_GRAY: {
            if (p[k].axis != PDE_AXIS_X) {
                break;
            }
            int *at = p[k].inverted ? &neg[p[k].bit] : &pos[p[k].bit];
            if (*at >= 0) {
                return PDE_EUNSUP;
            }
            *at = k;
            if (first_gray < 0) {
                first_gray = k;
            }
            break;
        }
        case PDE_PATTERN_PHASE:
            if (p[k].axis != PDE_AXIS_X) {
                break;
            }
            if (steps == 0) {
                steps = p[k].steps;
                period = p[k].period;
            } else if (p[k].steps != steps || p[k].period != period) {
                return PDE_EUNSUP; /* a second x phase sequence */
            }
            if (step_at[p[k].step] >= 0) {
                return PDE_EUNSUP;
            }
            step_at[p[k].step] = k;
            break;
        default:
            return PDE_EINVAL;
        }
    }
    if (white < 0 || black < 0) {
        return PDE_EUNSUP;
    }
    /* Gray bits: top..L, all present (bits above top fail pde_pattern_check) */
    const int top = pde_pattern_gray_top_bit(cfg->proj_width);
    int hi = -1, low = top + 1;
    for (int b = top; b >= 0; b--) {
        if (pos[b] >= 0 || neg[b] >= 0) {
            if (hi < 0) {
                hi = b;
            }
            low = b;
        }
    }
    const bool gray = hi >= 0;
    if (gray) {
        if (hi != top) {
            return PDE_EUNSUP; /* the top bits are missing: columns are ambiguous */
        }
        for (int b = low; b <= top; b++) {
            if (pos[b] < 0 && neg[b] < 0) {
                return PDE_EUNSUP; /* a gap */
            }
        }
    }
    const bool phase = steps > 0;
    if (phase) {
        for (int s = 0; s < steps; s++) {
            if (step_at[s] < 0) {
                return PDE_EUNSUP;
            }
        }
        if (!(period >= PDE_R(2)) || !(period < PDE_R(32768))) {
            return PDE_EUNSUP;
        }
    }
    if (!gray && !phase) {
        return PDE_EUNSUP;
    }
    if (gray && phase && !(PDE_R(2) * (pde_real)(1L << low) <= period)) {
        return PDE_EUNSUP;
    }
    if (!gray && phase && !(period >= (pde_real)cfg->proj_width)) {
        return PDE_EUNSUP;
    }
    /* order: references before Gray; pairs adjacent */
    bool pairs = false, singles = false;
    if (gray) {
        if (white > first_gray || black > first_gray) {
            return PDE_EORDER;
        }
        for (int b = low; b <= top; b++) {
            if (pos[b] >= 0 && neg[b] >= 0) {
                pairs = true;
                int a = pos[b] < neg[b] ? pos[b] : neg[b];
                int z = pos[b] < neg[b] ? neg[b] : pos[b];
                for (int k = a + 1; k < z; k++) {
                    bool skip = (p[k].kind == PDE_PATTERN_GRAY || p[k].kind == PDE_PATTERN_PHASE) &&
                                p[k].axis == PDE_AXIS_Y;
                    if (!skip) {
                        return PDE_EORDER;
                    }
                }
            } else {
                singles = true;
            }
        }
    }
    sum->pairs = pairs;
    sum->singles = singles;
    sum->gray = gray;
    sum->phase = phase;
    sum->gray_bits = gray ? top - low + 1 : 0;
    sum->steps = steps;
    sum->compact = phase && steps == 4 && cfg->bit_depth <= 14;
    sum->even = phase && steps % 2 == 0;
    if (d == NULL) {
        return 0;
    }

    pde_memset(d, 0, sizeof *d);
    d->width = cfg->width;
    d->height = cfg->height;
    d->bits = cfg->bit_depth;
    d->proj_width = cfg->proj_width;
    d->proj_height = cfg->proj_height;
    d->count = n;
    d->has_phase = phase;
    d->has_gray = gray;
    d->has_pairs = pairs;
    d->has_singles = singles;
    d->compact = sum->compact;
    d->even = sum->even;
    d->low_bit = gray ? low : 0;
    d->gray_bits = sum->gray_bits;
    d->steps = steps;
    const int bits = cfg->bit_depth;
    d->min_contrast = cfg->min_contrast > 0 ? cfg->min_contrast : 1 << (bits - 6);
    d->min_modulation = cfg->min_modulation > 0 ? cfg->min_modulation : 1 << (bits - 7);
    d->sat_level = cfg->sat_level > 0 ? cfg->sat_level : (1 << bits) - 1;
    d->weak_shift = cfg->weak_shift > 0 ? cfg->weak_shift : 1;
    if (cfg->window_q4 > 0) {
        d->window_q16 = (int32_t)cfg->window_q4 << 12;
    } else if (phase) {
        d->window_q16 = (int32_t)1 << (low + 14) > 65536 ? (int32_t)1 << (low + 14) : 65536;
    } else {
        d->window_q16 = ((int32_t)1 << (d->low_bit + 15)) + 4096;
    }
    d->strong_window_q16 = (int32_t)cfg->strong_window_q4 << 12;
    d->residual_q8 = cfg->residual_q8 > 0 ? cfg->residual_q8 : 64;
    d->max_bad_q8 = cfg->max_bad_q8 > 0 ? cfg->max_bad_q8 : 51;
    d->period = phase ? period : PDE_R(0);
    if (phase) {
        d->period_q16 = (int32_t)pde_floor(period * PDE_R(65536) + PDE_R(0.5));
        d->inv_period_q48 = (((int64_t)1 << 48) + d->period_q16 / 2) / d->period_q16;
    }
    /* phase weights */
    if (sum->compact) {
        static const int32_t c4[4] = {1, 0, -1, 0}, s4[4] = {0, 1, 0, -1};
        for (int s = 0; s < 4; s++) {
            d->wc[s] = c4[s];
            d->ws[s] = s4[s];
        }
        d->q = 0;
    } else if (phase) {
        const int64_t maxval = ((int64_t)1 << bits) - 1;
        for (int q = 16; q >= 0; q--) {
            int64_t sc = 0, ss = 0;
            for (int s = 0; s < steps; s++) {
                pde_real sn, cs;
                pde_sincos(PDE_TWO_PI * (pde_real)s / (pde_real)steps, &sn, &cs);
                d->wc[s] = (int32_t)pde_round(cs * (pde_real)(1L << q));
                d->ws[s] = (int32_t)pde_round(sn * (pde_real)(1L << q));
                sc += d->wc[s] < 0 ? -d->wc[s] : d->wc[s];
                ss += d->ws[s] < 0 ? -d->ws[s] : d->ws[s];
            }
            if (maxval * sc < INT32_MAX && maxval * ss < INT32_MAX) {
                d->q = q;
                break;
            }
        }
    }
    if (phase) {
        uint64_t den = (uint64_t)(uint32_t)steps << (unsigned)d->q;
        d->mod_scale_q32 = (uint32_t)((((uint64_t)1 << 33) + den / 2u) / den);
    }
    /* per-frame operations */
    bool code_done = false, c_done = false, s_done = false, r_done = false;
    for (int k = 0; k < n; k++) {
        const pde_pattern *pk = &p[k];
        d->key[k] = sl_key(pk);
        d->pbits[k] = sl_period_bits(pk);
        uint8_t op = SL_OP_SKIP, arg = 0, fl = 0;
        switch (pk->kind) {
        case PDE_PATTERN_WHITE:
        case PDE_PATTERN_BLACK: {
            bool is_white = pk->kind == PDE_PATTERN_WHITE;
            int other = is_white ? black : white;
            if (other > k) {
                op = SL_OP_REF_STORE;
                fl = is_white ? SL_F_WHITE : 0;
            } else {
                op = is_white ? SL_OP_WHITE_SECOND : SL_OP_BLACK_SECOND;
            }
            break;
        }
        case PDE_PATTERN_GRAY:
            if (pk->axis != PDE_AXIS_X) {
                break;
            }
            arg = (uint8_t)(pk->bit - low);
            if (pos[pk->bit] >= 0 && neg[pk->bit] >= 0) {
                int partner = pk->inverted ? pos[pk->bit] : neg[pk->bit];
                if (partner > k) {
                    op = SL_OP_PAIR_FIRST;
                } else {
                    op = SL_OP_PAIR_SECOND;
                    fl = pk->inverted ? SL_F_POS_FIRST : 0;
                }
            } else {
                op = SL_OP_SINGLE;
            }
            if (op != SL_OP_PAIR_FIRST && !code_done) {
                fl |= SL_F_CODE;
                code_done = true;
            }
            break;
        case PDE_PATTERN_PHASE:
            if (pk->axis != PDE_AXIS_X) {
                break;
            }
            op = SL_OP_PHASE;
            arg = (uint8_t)pk->step;
            if (sum->compact) {
                bool on_c = pk->step % 2 == 0;
                if (on_c && !c_done) {
                    fl |= SL_F_C;
                    c_done = true;
                }
                if (!on_c && !s_done) {
                    fl |= SL_F_S;
                    s_done = true;
                }
            } else if (!c_done) {
                fl |= SL_F_C | SL_F_S;
                c_done = s_done = true;
            }
            if (!r_done) {
                fl |= SL_F_R;
                r_done = true;
            }
            break;
        default:
            break;
        }
        d->op[k] = op;
        d->arg[k] = arg;
        d->first[k] = fl;
    }
    return 0;
}

/* state bytes per pixel and the plane sizes */
static size_t state_bytes(const sl_summary *s)
{
    size_t b = 2; /* ref */
    if (s->pairs) {
        b += 2;
    }
    if (s->singles) {
        b += 2;
    }
    if (s->gray) {
        b += s->gray_bits <= 7 ? 2u : 4u;
    }
    if (s->phase) {
        size_t w = s->compact ? 2u : 4u;
        b += (s->even ? 3u : 2u) * w;
    }
    return b;
}

int pde_sl_state_bytes(const pde_sl_config *cfg)
{
    sl_summary s;
    int err = plan(cfg, NULL, &s);
    if (err) {
        return err;
    }
    return (int)state_bytes(&s);
}

/* Carves the planes out of work (when d is not NULL) and returns the bytes needed. */
static size_t layout(const sl_summary *s, size_t npix, pde_sl_decoder *d, uint8_t *work)
{
    size_t off = 0;
#define SL_PLANE(ptr, type, cond)                                   \
    do {                                                            \
        if (cond) {                                                 \
            if (d != NULL) {                                        \
                d->ptr = (type *)(void *)(work + off);              \
            }                                                       \
            off += pde_align_up(npix * sizeof(type));               \
        }                                                           \
    } while (0)
    SL_PLANE(ref, uint16_t, true);
    SL_PLANE(pend, uint16_t, s->pairs);
    SL_PLANE(mid, uint16_t, s->singles);
    SL_PLANE(code16, uint16_t, s->gray && s->gray_bits <= 7);
    SL_PLANE(code32, uint32_t, s->gray && s->gray_bits > 7);
    SL_PLANE(c16, int16_t, s->phase && s->compact);
    SL_PLANE(s16, int16_t, s->phase && s->compact);
    SL_PLANE(r16, int16_t, s->phase && s->compact && s->even);
    SL_PLANE(c32, int32_t, s->phase && !s->compact);
    SL_PLANE(s32, int32_t, s->phase && !s->compact);
    SL_PLANE(r32, int32_t, s->phase && !s->compact && s->even);
#undef SL_PLANE
    return off;
}

int pde_sl_workspace_size(const pde_sl_config *cfg, size_t *bytes)
{
    sl_summary s;
    if (bytes == NULL) {
        return PDE_EINVAL;
    }
    int err = plan(cfg, NULL, &s);
    if (err) {
        return err;
    }
    *bytes = layout(&s, (size_t)cfg->width * (size_t)cfg->height, NULL, NULL);
    return 0;
}

int pde_sl_init(pde_sl_decoder *dec, const pde_sl_config *cfg, void *work, size_t work_size)
{
    sl_summary s;
    if (dec == NULL) {
        return PDE_EINVAL;
    }
    int err = plan(cfg, NULL, &s);
    if (err) {
        return err;
    }
    size_t need = layout(&s, (size_t)cfg->width * (size_t)cfg->height, NULL, NULL);
    if (work == NULL || work_size < need) {
        return PDE_ENOSPC;
    }
    if (((uintptr_t)work & (PDE_ALIGN - 1u)) != 0u) {
        return PDE_EINVAL;
    }
    err = plan(cfg, dec, &s);
    if (err) {
        return err;
    }
    layout(&s, (size_t)cfg->width * (size_t)cfg->height, dec, (uint8_t *)work);
    return 0;
}

void pde_sl_reset(pde_sl_decoder *dec)
{
    dec->next = 0;
}

bool pde_sl_complete(const pde_sl_decoder *dec)
{
    return dec->next == dec->count;
}

void pde_sl_sigma_model(const pde_sl_decoder *dec, pde_real noise_dn, pde_real *k, pde_real *floor_px)
{
    if (dec->has_phase) {
        *k = dec->period / PDE_TWO_PI * pde_sqrt(PDE_R(2) / (pde_real)dec->steps) * noise_dn;
        *floor_px = PDE_R(0);
    } else {
        *k = PDE_R(0);
        *floor_px = (pde_real)(1L << dec->low_bit) / pde_sqrt(PDE_R(12));
    }
}

/* ---- the pde_real reference finish -------------------------------------------------- */

static int finish_pixel(const sl_fin *d, pde_real period, size_t i, pde_real *x_out,
                        pde_real *mod_out, int32_t *xq_out, uint32_t *k_out)
{
    uint32_t ref = d->ref[i], g = 0, weak = 0;
    bool flag = false;
    if (d->has_gray) {
        sl_code_of(d, i, &g, &weak, &flag);
    }
    *mod_out = PDE_R(0.5) * (pde_real)(ref == SL_REF_SAT ? 0u : ref);
    int st = sl_check_refs(d, ref, flag);
    if (st != PDE_SL_VALID) {
        return st;
    }
    pde_real x = PDE_R(0);
    if (d->has_phase) {
        pde_real c, s, r = PDE_R(0);
        if (d->compact) {
            c = (pde_real)d->c16[i];
            s = (pde_real)d->s16[i];
            r = d->even ? (pde_real)d->r16[i] : PDE_R(0);
        } else {
            c = (pde_real)d->c32[i];
            s = (pde_real)d->s32[i];
            r = d->even ? (pde_real)d->r32[i] : PDE_R(0);
        }
        pde_real cs = pde_hypot(c, s);
        pde_real amp = cs * PDE_R(2) / ((pde_real)d->steps * (pde_real)(1L << d->q));
        *mod_out = amp;
        st = sl_check_phase(d, ref, (uint32_t)amp, (uint64_t)cs, (uint64_t)pde_fabs(r));
        if (st != PDE_SL_VALID) {
            return st;
        }
        pde_real th = pde_atan2(s, c);
        if (th < PDE_R(0)) {
            th += PDE_TWO_PI;
        }
        x = th / PDE_TWO_PI * period - PDE_R(0.5);
    }
    uint32_t k = 0;
    if (d->has_gray) {
        k = sl_gray_to_binary(g);
        pde_real w = (pde_real)(1L << d->low_bit);
        pde_real centre = (pde_real)k * w + PDE_R(0.5) * (w - PDE_R(1));
        if (d->has_phase) {
            x += period * pde_floor((centre - x) / period + PDE_R(0.5));
        } else {
            x = centre;
        }
    }
    pde_real xq = pde_floor(x * PDE_R(65536) + PDE_R(0.5));
    if (!(xq > PDE_R(-2147483648.0)) || !(xq < PDE_R(2147483647.0))) {
        return PDE_SL_OUTSIDE;
    }
    int32_t x_q16 = (int32_t)xq;
    if (d->has_gray) {
        st = sl_check_bits(d, g, weak, x_q16);
        if (st != PDE_SL_VALID) {
            return st;
        }
    }
    if (!sl_inside(d, x_q16)) {
        return PDE_SL_OUTSIDE;
    }
    *x_out = x;
    *xq_out = x_q16;
    *k_out = k;
    return PDE_SL_VALID;
}

int pde_sl_finish(pde_sl_decoder *dec, pde_real *x, pde_real *modulation, uint8_t *status)
{
    if (dec == NULL || x == NULL) {
        return PDE_EINVAL;
    }
    if (dec->next != dec->count) {
        return PDE_EORDER;
    }
    const pde_real nan = pde_nan();
    const sl_fin fin = sl_fin_of(dec);
    const pde_real period = dec->period;
    sl_tally t;
    sl_tally_clear(&t);
    const size_t w = (size_t)dec->width;
    for (size_t y = 0; y < (size_t)dec->height; y++) {
        bool prev = false;
        int32_t xp = 0;
        uint32_t kp = 0;
        for (size_t i = y * w; i < y * w + w; i++) {
            pde_real xi = nan, mi;
            int32_t xq = 0;
            uint32_t k = 0;
            int st = finish_pixel(&fin, period, i, &xi, &mi, &xq, &k);
            x[i] = st == PDE_SL_VALID ? xi : nan;
            if (modulation != NULL) {
                modulation[i] = mi;
            }
            if (status != NULL) {
                status[i] = (uint8_t)st;
            }
            t.counts[st]++;
            if (st == PDE_SL_VALID && prev) {
                sl_dir_update(&t, xp, kp, xq, k);
            }
            prev = st == PDE_SL_VALID;
            xp = xq;
            kp = k;
        }
    }
    sl_counts_clear(dec);
    sl_tally_add(dec, &t);
    return sl_verdict(dec);
}
