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

const char *pde_sl_cause_name(int cause)
{
    switch (cause) {
    case PDE_SL_CAUSE_NONE: return "none";
    case PDE_SL_CAUSE_OUT_OF_SYNC: return "out of sync";
    case PDE_SL_CAUSE_MOVED: return "moved";
    case PDE_SL_CAUSE_DARK: return "too dark";
    case PDE_SL_CAUSE_BLURRED: return "out of focus or blurred";
    case PDE_SL_CAUSE_SATURATED: return "saturated";
    case PDE_SL_CAUSE_TOO_LITTLE: return "too little of the wound seen";
    default: return "unknown";
    }
}

/* num / den in Q16, 0 for den = 0 */
static uint32_t q16_of(uint64_t num, uint64_t den)
{
    return den == 0u ? 0u : (uint32_t)((num * 65536u + den / 2u) / den);
}

int pde_sl_judge(const pde_sl_decoder *dec, int min_valid_q16, pde_sl_verdict *v)
{
    if (dec == NULL || v == NULL || min_valid_q16 < 0 || min_valid_q16 > 65536) {
        return PDE_EINVAL;
    }
    const uint32_t *c = dec->counts;
    uint64_t all = 0;
    for (int s = 0; s < PDE_SL_NSTATUS; s++) {
        all += c[s];
    }
    if (all == 0u) {
        return PDE_EORDER;
    }
    pde_memset(v, 0, sizeof *v);
    const uint64_t adequate = sl_adequate(c);
    const uint64_t lowmod = dec->n_lowmod < c[PDE_SL_SHADOW] ? dec->n_lowmod : c[PDE_SL_SHADOW];
    v->sequence_q16 = q16_of((uint64_t)c[PDE_SL_INCONSISTENT] + c[PDE_SL_MISMATCH] + dec->n_amb_lit,
                             adequate);
    v->dark_q16 = q16_of(c[PDE_SL_SHADOW] - lowmod, all);
    v->saturated_q16 = q16_of(c[PDE_SL_SATURATED], all);
    v->blurred_q16 = q16_of(c[PDE_SL_AMBIGUOUS] - dec->n_amb_lit + lowmod, adequate + lowmod);
    v->valid_q16 = q16_of(c[PDE_SL_VALID], all);
    for (int j = 0; j < 16; j++) {
        v->levels[j] = dec->n_level[j];
    }
    if (sl_verdict(dec) != 0) {
        bool sync = sl_reversed(dec) || v->sequence_q16 >= 32768u;
        v->cause = sync ? PDE_SL_CAUSE_OUT_OF_SYNC : PDE_SL_CAUSE_MOVED;
        v->fraction_q16 = v->sequence_q16;
        return 0;
    }
    const uint32_t need = min_valid_q16 > 0 ? (uint32_t)min_valid_q16 : 32768u;
    if (v->valid_q16 >= need) {
        v->cause = PDE_SL_CAUSE_NONE;
        v->fraction_q16 = v->valid_q16;
        return 0;
    }
    /* the largest loss, each over all pixels for the comparison */
    const uint64_t blur_n = (uint64_t)c[PDE_SL_AMBIGUOUS] - dec->n_amb_lit + lowmod;
    const uint64_t dark_n = c[PDE_SL_SHADOW] - lowmod, sat_n = c[PDE_SL_SATURATED];
    if (dark_n >= blur_n && dark_n >= sat_n) {
        v->cause = PDE_SL_CAUSE_DARK;
        v->fraction_q16 = v->dark_q16;
    } else if (sat_n >= blur_n) {
        v->cause = PDE_SL_CAUSE_SATURATED;
        v->fraction_q16 = v->saturated_q16;
    } else {
        v->cause = PDE_SL_CAUSE_BLURRED;
        v->fraction_q16 = v->blurred_q16;
    }
    return 0;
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
    bool pairs, singles, gray, phase, refs;
    int gray_bits, nseq;
    int steps[3], compact[3];
    bool even[3];
} sl_summary;

/* The beat of two periods a < b: a b / (b - a). */
static pde_real beat(pde_real a, pde_real b)
{
    return a * b / (b - a);
}

/* A beat spans a projector pw columns wide: within 2^-12 (a quarter column at 1024),
 * as a beat of exactly pw rounds a hair below it in float (test_sl_motion). */
static bool beat_spans(pde_real b, pde_real pw)
{
    return b >= pw - pw / PDE_R(4096);
}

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
        cfg->noise_q4 < 0 || cfg->noise_q4 > (1 << 20) || cfg->x_direction < -1 || cfg->x_direction > 1 ||
        cfg->hand_held < 0 || cfg->hand_held > 1 ||
        cfg->strong_window_q4 > 65535) {
        return PDE_EINVAL;
    }
    const pde_pattern *p = cfg->patterns;
    const int n = cfg->count;
    int white = -1, black = -1, pos[16], neg[16], step_at[3][64], first_gray = -1;
    int ngroup = 0, gsteps[3] = {0, 0, 0};
    pde_real gperiod[3] = {PDE_R(0), PDE_R(0), PDE_R(0)};
    uint8_t group_of[PDE_SL_MAX_FRAMES];
    for (int b = 0; b < 16; b++) {
        pos[b] = neg[b] = -1;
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
        case PDE_PATTERN_PHASE: {
            if (p[k].axis != PDE_AXIS_X) {
                break;
            }
            int g = 0;
            while (g < ngroup && (gsteps[g] != p[k].steps || gperiod[g] != p[k].period)) {
                g++;
            }
            if (g == ngroup) {
                if (ngroup == 3) {
                    return PDE_EUNSUP; /* a fourth x phase sequence */
                }
                for (int i = 0; i < 64; i++) {
                    step_at[g][i] = -1;
                }
                gsteps[g] = p[k].steps;
                gperiod[g] = p[k].period;
                ngroup++;
            }
            if (step_at[g][p[k].step] >= 0) {
                return PDE_EUNSUP;
            }
            step_at[g][p[k].step] = k;
            group_of[k] = (uint8_t)g;
            break;
        }
        default:
            return PDE_EINVAL;
        }
    }
    const bool refs = white >= 0 && black >= 0;
    if (white >= 0 && black < 0) {
        return PDE_EUNSUP; /* one reference without the other */
    }
    if (black >= 0 && white < 0) {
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
    const bool phase = ngroup > 0;
    /* the sequences by period, finest first; each complete */
    int ord[3] = {0, 1, 2};
    for (int a = 0; a < ngroup; a++) {
        for (int b = a + 1; b < ngroup; b++) {
            if (gperiod[ord[b]] < gperiod[ord[a]]) {
                int t = ord[a];
                ord[a] = ord[b];
                ord[b] = t;
            }
        }
    }
    for (int g = 0; g < ngroup; g++) {
        for (int st = 0; st < gsteps[g]; st++) {
            if (step_at[g][st] < 0) {
                return PDE_EUNSUP;
            }
        }
        if (!(gperiod[g] >= PDE_R(2)) || !(gperiod[g] < PDE_R(32768))) {
            return PDE_EUNSUP;
        }
    }
    const pde_real period = phase ? gperiod[ord[0]] : PDE_R(0);
    const int steps = phase ? gsteps[ord[0]] : 0;
    if (!gray && !phase) {
        return PDE_EUNSUP;
    }
    if (!refs && (gray || !phase)) {
        return PDE_EUNSUP; /* a Gray code needs its references */
    }
    if (gray && ngroup > 1) {
        return PDE_EUNSUP; /* Gray with temporal unwrapping: one or the other */
    }
    if (gray && phase && !(PDE_R(2) * (pde_real)(1L << low) <= period)) {
        return PDE_EUNSUP;
    }
    /* temporal unwrapping: the stages, absolute first */
    const pde_real pw = (pde_real)cfg->proj_width;
    int nstage = 0;
    int8_t coef[3][3] = {{0}};
    pde_real speriod[3] = {PDE_R(0), PDE_R(0), PDE_R(0)};
    if (!gray && phase) {
        const pde_real p0 = gperiod[ord[0]];
        const pde_real p1 = ngroup > 1 ? gperiod[ord[1]] : PDE_R(0);
        const pde_real p2 = ngroup > 2 ? gperiod[ord[2]] : PDE_R(0);
        if (ngroup == 1) {
            if (!(p0 >= pw)) {
                return PDE_EUNSUP;
            }
            nstage = 1;
            coef[0][0] = 1;
            speriod[0] = p0;
        } else if (ngroup == 2 && p1 >= pw) {
            /* a fine period with its one-period cue */
            nstage = 2;
            coef[0][1] = 1;
            speriod[0] = p1;
            coef[1][0] = 1;
            speriod[1] = p0;
        } else if (ngroup == 2) {
            /* two-frequency heterodyne: the beat spans the projector */
            if (!(p1 > p0) || !beat_spans(beat(p0, p1), pw)) {
                return PDE_EUNSUP;
            }
            nstage = 2;
            coef[0][0] = 1;
            coef[0][1] = -1;
            speriod[0] = beat(p0, p1);
            coef[1][0] = 1;
            speriod[1] = p0;
        } else if (p2 >= pw) {
            /* a chain: the one-period cue, a middle period, the fine one */
            nstage = 3;
            coef[0][2] = 1;
            speriod[0] = p2;
            coef[1][1] = 1;
            speriod[1] = p1;
            coef[2][0] = 1;
            speriod[2] = p0;
        } else {
            /* three-frequency heterodyne: the beat of the beats spans the projector */
            if (!(p1 > p0) || !(p2 > p1)) {
                return PDE_EUNSUP;
            }
            pde_real b01 = beat(p0, p1), b12 = beat(p1, p2);
            if (!(b12 > b01) || !beat_spans(beat(b01, b12), pw) || !(beat(b01, b12) < PDE_R(1e7))) {
                return PDE_EUNSUP;
            }
            nstage = 3;
            coef[0][0] = 1; /* (a0 - a1) - (a1 - a2) */
            coef[0][1] = -2;
            coef[0][2] = 1;
            speriod[0] = beat(b01, b12);
            coef[1][0] = 1;
            coef[1][1] = -1;
            speriod[1] = b01;
            coef[2][0] = 1;
            speriod[2] = p0;
        }
        if (nstage > 1 && !(speriod[0] < PDE_R(1e7))) {
            return PDE_EUNSUP;
        }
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
    sum->refs = refs;
    sum->gray_bits = gray ? top - low + 1 : 0;
    sum->nseq = ngroup;
    const int bits = cfg->bit_depth;
    for (int i = 0; i < 3; i++) {
        int st = i < ngroup ? gsteps[ord[i]] : 0;
        sum->steps[i] = st;
        sum->even[i] = st > 0 && st % 2 == 0;
        sum->compact[i] = st == 4 && bits <= 14 ? 4 : st == 3 && bits <= 14 ? 3 : 0;
    }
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
    d->has_refs = refs;
    d->compact = sum->compact[0] == 4;
    d->even = sum->even[0];
    d->low_bit = gray ? low : 0;
    d->gray_bits = sum->gray_bits;
    d->steps = steps;
    d->min_contrast = cfg->min_contrast > 0 ? cfg->min_contrast : 1 << (bits - 6);
    d->min_modulation = cfg->min_modulation > 0 ? cfg->min_modulation : 1 << (bits - 7);
    d->sat_level = cfg->sat_level > 0 ? cfg->sat_level : (1 << bits) - 1;
    d->weak_shift = cfg->weak_shift > 0 ? cfg->weak_shift : 1;
    /* the input noise (DN, per frame) and the single patterns' margin: 2 sigma of
     * v - (W + B) / 2, whose variance is 3/2 sigma^2 (2.45 sigma, rounded up) */
    const int32_t noise_q4 = cfg->noise_q4 > 0 ? cfg->noise_q4 : 48 << (bits > 10 ? bits - 10 : 0);
    d->single_margin = (int)((noise_q4 * 39 + 255) >> 8);
    d->single_margin = d->single_margin < 16383 ? d->single_margin : 16383;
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
    d->x_direction = cfg->x_direction;
    d->hand_held = cfg->hand_held;
    d->period = phase ? period : PDE_R(0);
    d->nseq = ngroup;
    for (int i = 0; i < ngroup; i++) {
        pde_sl_seq *sq = &d->seq[i];
        const int st = sum->steps[i];
        const pde_real per = gperiod[ord[i]];
        sq->steps = st;
        sq->even = sum->even[i];
        sq->compact = sum->compact[i];
        sq->period = per;
        sq->period_q16 = (int32_t)pde_floor(per * PDE_R(65536) + PDE_R(0.5));
        sq->inv_period_q48 = (((int64_t)1 << 48) + sq->period_q16 / 2) / sq->period_q16;
        if (sq->compact == 4) {
            static const int32_t c4[4] = {1, 0, -1, 0}, s4[4] = {0, 1, 0, -1};
            for (int j = 0; j < 4; j++) {
                sq->wc[j] = c4[j];
                sq->ws[j] = s4[j];
            }
            sq->q = 0;
        } else {
            const int64_t maxval = ((int64_t)1 << bits) - 1;
            for (int q = 16; q >= 0; q--) {
                int64_t sc = 0, ss = 0;
                for (int j = 0; j < st; j++) {
                    pde_real sn, cs;
                    pde_sincos(PDE_TWO_PI * (pde_real)j / (pde_real)st, &sn, &cs);
                    sq->wc[j] = (int32_t)pde_round(cs * (pde_real)(1L << q));
                    sq->ws[j] = (int32_t)pde_round(sn * (pde_real)(1L << q));
                    sc += sq->wc[j] < 0 ? -sq->wc[j] : sq->wc[j];
                    ss += sq->ws[j] < 0 ? -sq->ws[j] : sq->ws[j];
                }
                if (maxval * sc < INT32_MAX && maxval * ss < INT32_MAX) {
                    sq->q = q;
                    break;
                }
            }
            /* the 3-step int16 sums give these weights' sums exactly */
            if (sq->compact == 3 && !(sq->q >= 1 && sq->wc[0] == (int32_t)1 << sq->q &&
                                      sq->wc[1] == -((int32_t)1 << (sq->q - 1)) &&
                                      sq->wc[2] == sq->wc[1] && sq->ws[0] == 0 &&
                                      sq->ws[2] == -sq->ws[1])) {
                return PDE_EUNSUP; /* not reached: the rounding of cos, sin of 2 pi / 3 */
            }
        }
        uint64_t den = (uint64_t)(uint32_t)st << (unsigned)sq->q;
        sq->mod_scale_q32 = (uint32_t)((((uint64_t)1 << 33) + den / 2u) / den);
    }
    if (phase) {
        d->q = d->seq[0].q;
        d->period_q16 = d->seq[0].period_q16;
        d->inv_period_q48 = d->seq[0].inv_period_q48;
        d->mod_scale_q32 = d->seq[0].mod_scale_q32;
    }
    /* the stages of temporal unwrapping, and the modulation each needs: its position's
     * noise, P_s / (2 pi) sqrt(2 / N) sigma / A per unit coefficient (root sum of
     * squares over its sequences), below 1/16 of the next stage's period (4 sigma
     * within a quarter period) */
    d->nstage = nstage;
    for (int i = 0; i < nstage; i++) {
        pde_sl_stage *sg = &d->stage[i];
        pde_real c2 = PDE_R(0);
        for (int j = 0; j < 3; j++) {
            sg->coef[j] = coef[i][j];
            if (coef[i][j] != 0) {
                c2 += (pde_real)(coef[i][j] * coef[i][j]) * PDE_R(2) / (pde_real)sum->steps[j];
            }
        }
        sg->period = speriod[i];
        sg->period_q16 = (int64_t)pde_floor(speriod[i] * PDE_R(65536) + PDE_R(0.5));
        sg->inv_period_q48 = i == 0 ? 0 : (((int64_t)1 << 48) + sg->period_q16 / 2) / sg->period_q16;
        if (i + 1 < nstage) {
            pde_real need = PDE_R(16) * speriod[i] / PDE_TWO_PI * pde_sqrt(c2) *
                            ((pde_real)noise_q4 / PDE_R(16)) / speriod[i + 1];
            sg->need_amp = need < PDE_R(65535) ? (uint32_t)(-pde_floor(-need)) : 65535u;
        }
    }
    /* per-frame operations */
    bool code_done = false, ref_done = false;
    bool c_done[3] = {false, false, false}, s_done[3] = {false, false, false};
    bool r_done[3] = {false, false, false};
    for (int k = 0; k < n; k++) {
        const pde_pattern *pk = &p[k];
        d->key[k] = sl_key(pk);
        d->pbits[k] = sl_period_bits(pk);
        uint8_t op = SL_OP_SKIP, arg = 0, fl = 0, sqi = 0;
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
        case PDE_PATTERN_PHASE: {
            if (pk->axis != PDE_AXIS_X) {
                break;
            }
            op = SL_OP_PHASE;
            arg = (uint8_t)pk->step;
            int g = 0;
            while (ord[g] != group_of[k]) {
                g++;
            }
            sqi = (uint8_t)g;
            const int cp = sum->compact[g];
            if (cp == 4) {
                bool on_c = pk->step % 2 == 0;
                if (on_c && !c_done[g]) {
                    fl |= SL_F_C;
                    c_done[g] = true;
                }
                if (!on_c && !s_done[g]) {
                    fl |= SL_F_S;
                    s_done[g] = true;
                }
            } else if (cp == 3) {
                /* step 0 touches C' only, steps 1 and 2 both */
                if (!c_done[g]) {
                    fl |= SL_F_C;
                    c_done[g] = true;
                }
                if (pk->step != 0 && !s_done[g]) {
                    fl |= SL_F_S;
                    s_done[g] = true;
                }
            } else if (!c_done[g]) {
                fl |= SL_F_C | SL_F_S;
                c_done[g] = s_done[g] = true;
            }
            if (!r_done[g]) {
                fl |= SL_F_R;
                r_done[g] = true;
            }
            if (!refs) {
                /* no references: the ref plane keeps the phase frames' peak */
                fl |= ref_done ? SL_F_PEAK : SL_F_PEAK | SL_F_PEAK_FIRST;
                ref_done = true;
            }
            break;
        }
        default:
            break;
        }
        d->op[k] = op;
        d->arg[k] = arg;
        d->sqi[k] = sqi;
        d->first[k] = fl;
    }
    return 0;
}

/* state bytes per pixel and the plane sizes */
static size_t state_bytes(const sl_summary *s)
{
    size_t b = 2; /* ref (or, without references, the phase frames' peak) */
    if (s->pairs) {
        b += 2;
    }
    if (s->singles) {
        b += 2;
    }
    if (s->gray) {
        b += s->gray_bits <= 7 ? 2u : 4u;
    }
    for (int i = 0; i < s->nseq; i++) {
        size_t w = s->compact[i] != 0 ? 2u : 4u;
        b += (s->even[i] ? 3u : 2u) * w;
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
    for (int i = 0; i < s->nseq; i++) {
        const bool c = s->compact[i] != 0, e = s->even[i];
        SL_PLANE(seq[i].c16, int16_t, c);
        SL_PLANE(seq[i].s16, int16_t, c);
        SL_PLANE(seq[i].r16, int16_t, c && e);
        SL_PLANE(seq[i].c32, int32_t, !c);
        SL_PLANE(seq[i].s32, int32_t, !c);
        SL_PLANE(seq[i].r32, int32_t, !c && e);
    }
    if (d != NULL) {
        d->c16 = d->seq[0].c16;
        d->s16 = d->seq[0].s16;
        d->r16 = d->seq[0].r16;
        d->c32 = d->seq[0].c32;
        d->s32 = d->seq[0].s32;
        d->r32 = d->seq[0].r32;
    }
#undef SL_PLANE
    return off;
}

int pde_sl_check(const pde_sl_config *cfg)
{
    sl_summary s;
    return plan(cfg, NULL, &s);
}

size_t pde_sl_workspace_size(const pde_sl_config *cfg)
{
    sl_summary s;
    if (plan(cfg, NULL, &s) != 0) {
        return 0;
    }
    return layout(&s, (size_t)cfg->width * (size_t)cfg->height, NULL, NULL);
}

int pde_sl_init(pde_sl_decoder *dec, const pde_sl_config *cfg, void *work, size_t work_bytes)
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
    if (work == NULL || work_bytes < need) {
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

/* Sequence sq's sums at pixel i in the general path's scale, as pde_real. */
static void real_sums(const pde_sl_seq *sq, size_t i, pde_real *c, pde_real *s, pde_real *r)
{
    if (sq->compact == 4) {
        *c = (pde_real)sq->c16[i];
        *s = (pde_real)sq->s16[i];
        *r = (pde_real)sq->r16[i];
    } else if (sq->compact == 3) {
        *c = (pde_real)((int32_t)sq->c16[i] * ((int32_t)1 << (sq->q - 1)));
        *s = (pde_real)((int32_t)sq->s16[i] * sq->ws[1]);
        *r = PDE_R(0);
    } else {
        *c = (pde_real)sq->c32[i];
        *s = (pde_real)sq->s32[i];
        *r = sq->even ? (pde_real)sq->r32[i] : PDE_R(0);
    }
}

/* The phase of sequence sq at pixel i in turns [0, 1) and its checks. */
static int real_phase(const sl_fin *d, const pde_sl_seq *sq, size_t i, uint32_t ref, pde_real *turns,
                      pde_real *amp_out)
{
    pde_real c, s, r;
    real_sums(sq, i, &c, &s, &r);
    pde_real cs = pde_hypot(c, s);
    pde_real amp = cs * PDE_R(2) / ((pde_real)sq->steps * (pde_real)(1L << sq->q));
    *amp_out = amp;
    int st = sl_check_phase_seq(d, sq, ref, (uint32_t)amp, (uint64_t)cs, (uint64_t)pde_fabs(r));
    if (st != PDE_SL_VALID) {
        return st;
    }
    pde_real th = pde_atan2(s, c);
    if (th < PDE_R(0)) {
        th += PDE_TWO_PI;
    }
    *turns = th / PDE_TWO_PI;
    return PDE_SL_VALID;
}

/* fx_temporal in pde_real. */
static int real_temporal(const sl_fin *d, size_t i, uint32_t ref, pde_real *x_out, pde_real *mod_out,
                         uint32_t *k_out)
{
    pde_real t[3] = {PDE_R(0), PDE_R(0), PDE_R(0)}, amin = PDE_R(1e30);
    for (int q = 0; q < d->nseq; q++) {
        pde_real amp;
        int st = real_phase(d, &d->seq[q], i, ref, &t[q], &amp);
        if (q == 0) {
            *mod_out = amp;
        }
        if (st != PDE_SL_VALID) {
            return st;
        }
        amin = amp < amin ? amp : amin;
    }
    pde_real x = PDE_R(0);
    for (int g = 0; g < d->nstage; g++) {
        const pde_sl_stage *sg = &d->stage[g];
        pde_real ang = PDE_R(0);
        for (int q = 0; q < d->nseq; q++) {
            ang += (pde_real)sg->coef[q] * t[q];
        }
        ang -= pde_floor(ang);
        pde_real frac = ang * sg->period - PDE_R(0.5);
        if (g == 0) {
            x = frac;
        } else {
            pde_real prev = x < PDE_R(-16384) ? PDE_R(-16384) : x > PDE_R(16384) ? PDE_R(16384) : x;
            pde_real n = pde_floor((prev - frac) / sg->period + PDE_R(0.5));
            x = frac + n * sg->period;
            if (pde_fabs(prev - x) > sg->period / PDE_R(4)) {
                return PDE_SL_MISMATCH;
            }
            if (g == d->nstage - 1) {
                *k_out = (uint32_t)(int32_t)n;
            }
        }
        if ((pde_real)sg->need_amp > (pde_real)(uint32_t)amin) {
            return PDE_SL_SHADOW;
        }
    }
    if (!(x >= PDE_R(-16384)) || !(x <= PDE_R(16384))) {
        return PDE_SL_OUTSIDE;
    }
    *x_out = x;
    return PDE_SL_VALID;
}

static int finish_pixel(const sl_fin *d, pde_real period, size_t i, pde_real *x_out,
                        pde_real *mod_out, int32_t *xq_out, uint32_t *k_out, int *level)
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
    if (d->has_phase && d->nstage > 1) {
        uint32_t k = 0;
        st = real_temporal(d, i, ref, &x, mod_out, &k);
        if (st != PDE_SL_VALID) {
            return st;
        }
        pde_real xq = pde_floor(x * PDE_R(65536) + PDE_R(0.5));
        if (!sl_inside(d, (int32_t)xq)) {
            return PDE_SL_OUTSIDE;
        }
        *x_out = x;
        *xq_out = (int32_t)xq;
        *k_out = k;
        return PDE_SL_VALID;
    }
    if (d->has_phase) {
        pde_real turns, amp;
        st = real_phase(d, &d->seq[0], i, ref, &turns, &amp);
        *mod_out = amp;
        if (st != PDE_SL_VALID) {
            return st;
        }
        x = turns * period - PDE_R(0.5);
    }
    uint32_t k = 0;
    if (d->has_gray && !d->has_phase) {
        int32_t xq;
        st = sl_gray_level(d, g, weak, &xq, level);
        if (st != PDE_SL_VALID) {
            return st;
        }
        k = sl_gray_to_binary(g) >> (unsigned)(*level - d->low_bit);
        if (!sl_inside(d, xq)) {
            return PDE_SL_OUTSIDE;
        }
        *x_out = (pde_real)xq / PDE_R(65536);
        *xq_out = xq;
        *k_out = k;
        return PDE_SL_VALID;
    }
    if (d->has_gray) {
        k = sl_gray_to_binary(g);
        pde_real w = (pde_real)(1L << d->low_bit);
        pde_real centre = (pde_real)k * w + PDE_R(0.5) * (w - PDE_R(1));
        x += period * pde_floor((centre - x) / period + PDE_R(0.5));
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

int pde_sl_finish_levels(pde_sl_decoder *dec, pde_real *x, pde_real *modulation, uint8_t *status,
                         uint8_t *level)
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
        sl_order ord = {false, 0, 0};
        for (size_t i = y * w; i < y * w + w; i++) {
            pde_real xi = nan, mi;
            int32_t xq = 0;
            uint32_t k = 0;
            int lv = 0;
            int st = finish_pixel(&fin, period, i, &xi, &mi, &xq, &k, &lv);
            x[i] = st == PDE_SL_VALID ? xi : nan;
            if (modulation != NULL) {
                modulation[i] = mi;
            }
            if (status != NULL) {
                status[i] = (uint8_t)st;
            }
            if (level != NULL) {
                level[i] = (uint8_t)(st == PDE_SL_VALID ? lv : 0);
            }
            t.counts[st]++;
            if (fin.has_gray && !fin.has_phase && st == PDE_SL_VALID) {
                t.n_level[lv & 15]++;
                t.n_amb_lit += sl_fallback_counts(&fin, i, lv);
            }
            if (fin.has_phase && st == PDE_SL_SHADOW && fin.ref[i] != SL_REF_SAT &&
                fin.ref[i] >= fin.min_contrast) {
                t.n_lowmod++;
            }
            t.n_amb_lit += st == PDE_SL_AMBIGUOUS && sl_amb_counts(&fin, i, (uint32_t)mi);
            if (!fin.has_phase || fin.nstage > 1) {
                sl_order_update(&fin, &t, &ord, i, st == PDE_SL_VALID, lv, k);
            }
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
    dec->degenerate = pde_sl__degenerate(dec);
    return sl_verdict(dec);
}

int pde_sl_finish(pde_sl_decoder *dec, pde_real *x, pde_real *modulation, uint8_t *status)
{
    return pde_sl_finish_levels(dec, x, modulation, status, NULL);
}
