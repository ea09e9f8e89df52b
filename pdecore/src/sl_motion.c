/*
 * Hand motion around the structured-light decoder (pdecore/sl_motion.h): the even-step
 * residual's motion part fitted per tile and subtracted before the finish, and the
 * islands of another period rejected after it.
 */
#include "pdecore/sl_motion.h"
#include "pdecore/pdmath.h"
#include "sl_internal.h"

#define SLM_MIN_FIT 64 /* pixels a tile's fit needs */

/* one tile's least-squares sums of R ~ a C + b S */
typedef struct slm_sums {
    int64_t cc, cs, ss, rc, rs;
    int64_t n;
} slm_sums;

static int slm_tile(const pde_sl_motion_config *cfg)
{
    return cfg != NULL && cfg->tile != 0 ? cfg->tile : 32;
}

static int slm_check_cfg(const pde_sl_motion_config *cfg)
{
    if (cfg == NULL) {
        return 0;
    }
    int t = slm_tile(cfg);
    return t < 8 || t > 256 || cfg->max_coef_q12 < 0 || cfg->max_coef_q12 > 8192 ? PDE_EINVAL : 0;
}

size_t pde_sl_motion_workspace_size(const pde_sl_decoder *dec, const pde_sl_motion_config *cfg)
{
    if (dec == NULL || dec->width < 1 || dec->height < 1 || slm_check_cfg(cfg) != 0) {
        return 0;
    }
    int t = slm_tile(cfg);
    size_t tiles = ((size_t)dec->width + (size_t)t - 1u) / (size_t)t;
    return pde_align_up(tiles * (sizeof(slm_sums) + 2u * sizeof(int32_t)));
}

/* the sequence's sums at pixel i, in one scale (C, S shifted down by q: DN) */
static void slm_get(const pde_sl_seq *sq, size_t i, int32_t *c, int32_t *s, int32_t *r)
{
    if (sq->compact == 4) {
        *c = sq->c16[i];
        *s = sq->s16[i];
        *r = sq->r16[i];
    } else {
        *c = sq->c32[i] >> sq->q;
        *s = sq->s32[i] >> sq->q;
        *r = sq->r32[i];
    }
}

static void slm_put(const pde_sl_seq *sq, size_t i, int64_t r)
{
    if (sq->compact == 4) {
        sq->r16[i] = (int16_t)(r > INT16_MAX ? INT16_MAX : r < INT16_MIN ? INT16_MIN : r);
    } else {
        sq->r32[i] = (int32_t)(r > INT32_MAX ? INT32_MAX : r < INT32_MIN ? INT32_MIN : r);
    }
}

static int64_t slm_abs(int64_t v)
{
    return v < 0 ? -v : v;
}

/* a C + b S in the sums' scale, a and b in Q12 */
static int64_t slm_pred(int32_t a, int32_t b, int32_t c, int32_t s)
{
    int64_t p = (int64_t)a * c + (int64_t)b * s;
    return p >= 0 ? (p + 2048) >> 12 : -((-p + 2048) >> 12);
}

/* Solves the tile's 2 x 2 normal equations; false when too few pixels or singular. */
static bool slm_solve(const slm_sums *m, int32_t *a, int32_t *b)
{
    if (m->n < SLM_MIN_FIT) {
        return false;
    }
    const pde_real n = (pde_real)m->n;
    const pde_real cc = (pde_real)m->cc / n, cs = (pde_real)m->cs / n, ss = (pde_real)m->ss / n;
    const pde_real rc = (pde_real)m->rc / n, rs = (pde_real)m->rs / n;
    const pde_real det = cc * ss - cs * cs;
    if (!(det > PDE_R(1e-6) * (cc * ss)) || !(cc > 0) || !(ss > 0)) {
        return false;
    }
    pde_real fa = (rc * ss - rs * cs) / det, fb = (rs * cc - rc * cs) / det;
    fa = fa > PDE_R(2) ? PDE_R(2) : fa < PDE_R(-2) ? PDE_R(-2) : fa;
    fb = fb > PDE_R(2) ? PDE_R(2) : fb < PDE_R(-2) ? PDE_R(-2) : fb;
    *a = (int32_t)pde_round(fa * PDE_R(4096));
    *b = (int32_t)pde_round(fb * PDE_R(4096));
    return true;
}

/* Accumulates rows y0..y1-1 of sequence sq into the tiles' sums; with fit (second
 * pass), only the pixels the tile's first fit explains within a quarter of |C| + |S|. */
static void slm_accumulate(const pde_sl_decoder *dec, const pde_sl_seq *sq, int tile, int y0,
                           int y1, slm_sums *sums, const int32_t *fit)
{
    const size_t w = (size_t)dec->width;
    const int64_t min_cs = 2 * (int64_t)sq->steps * dec->min_modulation;
    for (int y = y0; y < y1; y++) {
        for (size_t xx = 0; xx < w; xx++) {
            const size_t i = (size_t)y * w + xx;
            const uint16_t ref = dec->ref[i];
            if (ref == 0xFFFFu || ref < dec->min_contrast) {
                continue;
            }
            int32_t c, s, r;
            slm_get(sq, i, &c, &s, &r);
            const int64_t mag = slm_abs(c) + slm_abs(s);
            if (mag < min_cs) {
                continue;
            }
            const size_t t = xx / (size_t)tile;
            if (fit != NULL && 4 * slm_abs((int64_t)r - slm_pred(fit[2 * t], fit[2 * t + 1], c, s)) > mag) {
                continue;
            }
            slm_sums *m = &sums[t];
            m->cc += (int64_t)c * c;
            m->cs += (int64_t)c * s;
            m->ss += (int64_t)s * s;
            m->rc += (int64_t)r * c;
            m->rs += (int64_t)r * s;
            m->n++;
        }
    }
}

/* One sequence: tile row by tile row, fit twice, subtract. */
static void slm_sequence(pde_sl_decoder *dec, const pde_sl_seq *sq, int tile, int32_t max_coef,
                         slm_sums *sums, int32_t *fit, pde_sl_motion_stats *st)
{
    const size_t w = (size_t)dec->width, tiles = (w + (size_t)tile - 1u) / (size_t)tile;
    for (int y0 = 0; y0 < dec->height; y0 += tile) {
        const int y1 = y0 + tile < dec->height ? y0 + tile : dec->height;
        for (int pass = 0; pass < 2; pass++) {
            for (size_t t = 0; t < tiles; t++) {
                slm_sums z = {0, 0, 0, 0, 0, 0};
                sums[t] = z;
            }
            slm_accumulate(dec, sq, tile, y0, y1, sums, pass ? fit : NULL);
            for (size_t t = 0; t < tiles; t++) {
                int32_t a = 0, b = 0;
                if (!slm_solve(&sums[t], &a, &b)) {
                    a = b = 0;
                }
                fit[2 * t] = a;
                fit[2 * t + 1] = b;
            }
        }
        for (size_t t = 0; t < tiles; t++) {
            int32_t a = fit[2 * t], b = fit[2 * t + 1];
            if (sums[t].n < SLM_MIN_FIT) {
                continue;
            }
            st->tiles++;
            int32_t big = a < 0 ? -a : a;
            big = b > big ? b : -b > big ? -b : big;
            if (big > max_coef) {
                st->refused++;
                continue;
            }
            st->corrected++;
            st->max_coef_q12 = big > st->max_coef_q12 ? big : st->max_coef_q12;
            const size_t x0 = t * (size_t)tile, x1 = x0 + (size_t)tile < w ? x0 + (size_t)tile : w;
            for (int y = y0; y < y1; y++) {
                for (size_t xx = x0; xx < x1; xx++) {
                    const size_t i = (size_t)y * w + xx;
                    int32_t c, s, r;
                    slm_get(sq, i, &c, &s, &r);
                    slm_put(sq, i, (int64_t)r - slm_pred(a, b, c, s));
                }
            }
        }
    }
}

static int slm_compensate(pde_sl_decoder *dec, const pde_sl_motion_config *cfg, void *work,
                          size_t work_bytes, pde_sl_motion_stats *stats);

int pde_sl_motion_compensate(pde_sl_decoder *dec, const pde_sl_motion_config *cfg, void *work,
                             size_t work_bytes, pde_sl_motion_stats *stats)
{
    pde_sl_motion_stats st = {0, 0, 0, 0};
    if (stats != NULL) {
        *stats = st;
    }
    if (dec == NULL || work == NULL || slm_check_cfg(cfg) != 0) {
        return PDE_EINVAL;
    }
    if (dec->next != dec->count) {
        return PDE_EORDER;
    }
    return slm_compensate(dec, cfg, work, work_bytes, stats);
}

int pde_sl_band_motion_compensate(pde_sl_decoder *dec, const pde_sl_band *bands, int nbands,
                                  const pde_sl_motion_config *cfg, void *work, size_t work_bytes,
                                  pde_sl_motion_stats *stats)
{
    pde_sl_motion_stats st = {0, 0, 0, 0};
    if (stats != NULL) {
        *stats = st;
    }
    if (dec == NULL || bands == NULL || nbands < 1 || work == NULL || slm_check_cfg(cfg) != 0) {
        return PDE_EINVAL;
    }
    for (int i = 0; i < nbands; i++) {
        const pde_sl_band *b = &bands[i];
        if (b->index != i || b->nbands != nbands || b->finished ||
            b->y0 != (i == 0 ? 0 : bands[i - 1].y1) || (i == nbands - 1 && b->y1 != dec->height)) {
            return PDE_EINVAL;
        }
        if (dec->next + b->next != dec->count) {
            return PDE_EORDER;
        }
    }
    return slm_compensate(dec, cfg, work, work_bytes, stats);
}

/* the compensation itself, once every frame is in dec's state (fed whole or in bands) */
static int slm_compensate(pde_sl_decoder *dec, const pde_sl_motion_config *cfg, void *work,
                          size_t work_bytes, pde_sl_motion_stats *stats)
{
    pde_sl_motion_stats st = {0, 0, 0, 0};
    const size_t need = pde_sl_motion_workspace_size(dec, cfg);
    if (need == 0) {
        return PDE_EINVAL;
    }
    if (work_bytes < need) {
        return PDE_ENOSPC;
    }
    const int tile = slm_tile(cfg);
    const int32_t max_coef = cfg != NULL && cfg->max_coef_q12 != 0 ? cfg->max_coef_q12 : 2458;
    const size_t tiles = ((size_t)dec->width + (size_t)tile - 1u) / (size_t)tile;
    slm_sums *sums = (slm_sums *)work;
    int32_t *fit = (int32_t *)(void *)(sums + tiles);
    for (int q = 0; q < dec->nseq && q < 3; q++) {
        const pde_sl_seq *sq = &dec->seq[q];
        if (!sq->even || (sq->compact == 4 ? sq->r16 == NULL : sq->r32 == NULL) || dec->ref == NULL) {
            continue;
        }
        slm_sequence(dec, sq, tile, max_coef, sums, fit, &st);
    }
    if (stats != NULL) {
        *stats = st;
    }
    return 0;
}

/* ---- islands -------------------------------------------------------------------------- */

#define SLM_MARK 0x80u

size_t pde_sl_islands_workspace_size(int width, int height)
{
    if (width < 1 || height < 1 || width > 16384 || height > 16384) {
        return 0;
    }
    return pde_align_up((size_t)width * (size_t)height * sizeof(uint32_t));
}

static bool slm_joins(const int32_t *x, size_t a, size_t b, int32_t jump)
{
    if (x[b] == PDE_SL_X_INVALID) {
        return false;
    }
    int64_t d = (int64_t)x[a] - (int64_t)x[b];
    return (d < 0 ? -d : d) < jump;
}

int pde_sl_islands(int width, int height, int32_t *x_q16, uint8_t *status, int32_t jump_q16,
                   int min_px, void *work, size_t work_bytes, uint32_t *rejected,
                   uint32_t *regions)
{
    if (rejected != NULL) {
        *rejected = 0;
    }
    if (regions != NULL) {
        *regions = 0;
    }
    const size_t need = pde_sl_islands_workspace_size(width, height);
    if (x_q16 == NULL || status == NULL || work == NULL || need == 0 || jump_q16 < 1 || min_px < 1) {
        return PDE_EINVAL;
    }
    if (work_bytes < need) {
        return PDE_ENOSPC;
    }
    uint32_t *queue = (uint32_t *)work;
    const size_t w = (size_t)width, n = w * (size_t)height;
    uint32_t nrej = 0, nreg = 0;
    for (size_t s = 0; s < n; s++) {
        if (x_q16[s] == PDE_SL_X_INVALID || (status[s] & SLM_MARK) != 0u) {
            continue;
        }
        /* breadth-first over the region of s; queue[0..len) holds it */
        size_t len = 0, head = 0;
        bool contact = false; /* a valid neighbour across a jump: another period's */
        queue[len++] = (uint32_t)s;
        status[s] |= SLM_MARK;
        while (head < len) {
            const size_t i = queue[head++], xx = i % w;
            size_t nb[4];
            int k = 0;
            if (xx > 0) {
                nb[k++] = i - 1u;
            }
            if (xx + 1u < w) {
                nb[k++] = i + 1u;
            }
            if (i >= w) {
                nb[k++] = i - w;
            }
            if (i + w < n) {
                nb[k++] = i + w;
            }
            for (int j = 0; j < k; j++) {
                const size_t m = nb[j];
                if (x_q16[m] == PDE_SL_X_INVALID) {
                    continue;
                }
                if (!slm_joins(x_q16, i, m, jump_q16)) {
                    contact = true;
                } else if ((status[m] & SLM_MARK) == 0u) {
                    status[m] |= SLM_MARK;
                    queue[len++] = (uint32_t)m;
                }
            }
        }
        if (len < (size_t)min_px && (contact || 4u * len < (size_t)min_px)) {
            for (size_t t = 0; t < len; t++) {
                /* still marked (visited): the mark is cleared below */
                status[queue[t]] = (uint8_t)(SLM_MARK | PDE_SL_MISMATCH);
                x_q16[queue[t]] = PDE_SL_X_INVALID;
            }
            nrej += (uint32_t)len;
        } else {
            nreg++;
        }
    }
    for (size_t i = 0; i < n; i++) {
        status[i] &= (uint8_t)~SLM_MARK;
    }
    if (rejected != NULL) {
        *rejected = nrej;
    }
    if (regions != NULL) {
        *regions = nreg;
    }
    return 0;
}

/* ---- a repeated frame in a 3-step sequence (called by the finishes, sl_internal.h) ---- */

/* Three steps fit any three values, so no pixel shows a repeated frame; but the image
 * does: with steps j and k showing the same pattern the sums C' = 2 v0 - v1 - v2 and
 * S' = v1 - v2 (3 B cos, sqrt 3 B sin) lie on one line through the origin at every
 * pixel. So over the pixels in good light with a strong phase (|C'| + |S'| >= 8
 * min_modulation), the smaller eigenvalue of the second moments of (C', sqrt 3 S') must
 * exceed 16 min_modulation^2 (noise alone gives 6 sigma^2, about a sixth of it; a
 * phase seen over a quarter of its period gives 30 times more). Checked on the fine
 * sequences (P <= W / 4), whose phases the view covers; the one-period cue's repeated
 * frame breaks the stage below it (MISMATCH). Integer only. */
bool pde_sl__degenerate(const pde_sl_decoder *d)
{
    const int64_t m = d->min_modulation > 0 ? d->min_modulation : 1;
    const size_t n = (size_t)d->width * (size_t)d->height;
    for (int q = 0; q < d->nseq && q < 3; q++) {
        const pde_sl_seq *sq = &d->seq[q];
        if (sq->compact != 3 || sq->c16 == NULL || sq->s16 == NULL || d->ref == NULL ||
            (int64_t)sq->period_q16 * 4 > ((int64_t)d->proj_width << 16)) {
            continue;
        }
        int64_t scc = 0, scs = 0, sss = 0, cnt = 0;
        for (size_t i = 0; i < n; i++) {
            const uint16_t ref = d->ref[i];
            if (ref == 0xFFFFu || ref < 4u * (uint32_t)d->min_contrast) {
                continue;
            }
            const int32_t c = sq->c16[i], s = sq->s16[i];
            if ((c < 0 ? -c : c) + (s < 0 ? -s : s) < 8 * m) {
                continue;
            }
            scc += (int64_t)c * c;
            scs += (int64_t)c * s;
            sss += (int64_t)s * s;
            cnt++;
        }
        if (cnt < 256) {
            continue;
        }
        /* means of C'^2, C' S', 3 S'^2 (each below 2^34 for 14-bit input) */
        const int64_t a = scc / cnt, b = scs / cnt, c = 3 * (sss / cnt), t = 16 * m * m;
        if (a + c < 4 * t) {
            continue; /* too faint to judge */
        }
        /* lambda_min < t: a < t, c < t, or (a - t)(c - t) < 3 b^2 */
        if (a < t || c < t || (a - t) * (c - t) < 3 * b * b) {
            return true;
        }
    }
    return false;
}

/* ---- a repeated Gray frame (single patterns) ---------------------------------------- */

int pde_sl_gray_repeat(const pde_sl_decoder *dec, const pde_sl_band *bands, int nbands,
                       pde_sl_repeat *out)
{
    if (dec == NULL || out == NULL || (bands == NULL && nbands != 0) || nbands < 0) {
        return PDE_EINVAL;
    }
    for (int i = 0; i < nbands; i++) {
        if (bands[i].nbands != nbands || bands[i].index != i || bands[i].finished) {
            return PDE_EINVAL;
        }
        if (dec->next + bands[i].next != dec->count) {
            return PDE_EORDER;
        }
    }
    if (nbands == 0 && dec->next != dec->count) {
        return PDE_EORDER;
    }
    out->frame = -1;
    out->pixels = out->differ = 0;
    /* the pairs: consecutive single Gray frames of adjacent bits (axis-y frames between
     * them passed over) */
    int16_t pk[16];
    uint8_t pa[16], pb[16];
    int np = 0, prev = -1;
    for (int k = 0; k < dec->count && dec->has_singles; k++) {
        if (dec->op[k] == SL_OP_SKIP) {
            continue;
        }
        if (dec->op[k] == SL_OP_SINGLE && prev >= 0 && dec->op[prev] == SL_OP_SINGLE &&
            (dec->arg[k] == dec->arg[prev] + 1 || dec->arg[k] + 1 == dec->arg[prev]) && np < 16) {
            pk[np] = (int16_t)k;
            pa[np] = dec->arg[prev];
            pb[np] = dec->arg[k];
            np++;
        }
        prev = k;
    }
    if (np == 0) {
        return 0;
    }
    uint32_t n[16] = {0}, ones[16] = {0}, differ[16] = {0};
    const uint32_t gmask = (1u << (unsigned)dec->gray_bits) - 1u;
    const size_t npx = (size_t)dec->width * (size_t)dec->height;
    for (size_t i = 0; i < npx; i++) {
        uint32_t ref = dec->ref[i];
        if (ref == SL_REF_SAT || ref < (uint32_t)dec->min_contrast) {
            continue;
        }
        uint32_t w = dec->code16 != NULL ? dec->code16[i] : dec->code32[i];
        unsigned ws = dec->code16 != NULL ? SL_C16_WS : SL_C32_WS;
        uint32_t g = w & gmask, weak = (w >> ws) & gmask;
        for (int p = 0; p < np; p++) {
            uint32_t a = 1u << (unsigned)pa[p], b = 1u << (unsigned)pb[p];
            if ((weak & (a | b)) != 0u) {
                continue;
            }
            n[p]++;
            ones[p] += (g & a) != 0u;
            differ[p] += ((g & a) != 0u) != ((g & b) != 0u);
        }
    }
    for (int p = 0; p < np; p++) {
        /* two bits of one Gray code differ near every transition of the coarser one: where
         * it takes both values they differ in a good part of the view */
        if (n[p] >= 256u && ones[p] >= n[p] / 10u && n[p] - ones[p] >= n[p] / 10u &&
            (uint64_t)differ[p] * 64u < n[p]) {
            out->frame = pk[p];
            out->pixels = n[p];
            out->differ = differ[p];
            return 0;
        }
    }
    return 0;
}
