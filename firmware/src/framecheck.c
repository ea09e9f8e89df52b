/*
 * The capture's own checks beside the decoder (see fw/framecheck.h).
 */
#include "fw/framecheck.h"
#include "fw/status.h"
#include "pdecore/sl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* one row's values into out (width) */
static void read_row(const hal_frame *f, int y, uint16_t *out)
{
    const uint8_t *row = f->data + (size_t)y * (size_t)f->stride;
    if (f->format == HAL_PIX_Y8) {
        for (int x = 0; x < f->width; x++) {
            out[x] = row[x];
        }
    } else if (f->format == HAL_PIX_Y16) {
        uint16_t mask = (uint16_t)((1u << f->bit_depth) - 1u);
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
        memcpy(out, row, (size_t)f->width * 2u); /* the samples' own order: no byte assembly */
        int x = 0;
        for (; x + 8 <= f->width; x += 8) { /* blocks of 8: a fixed count, in vectors */
            for (int k = 0; k < 8; k++) {
                out[x + k] = (uint16_t)(out[x + k] & mask);
            }
        }
        for (; x < f->width; x++) {
            out[x] = (uint16_t)(out[x] & mask);
        }
#else
        for (int x = 0; x < f->width; x++) {
            out[x] = (uint16_t)((row[2 * x] | row[2 * x + 1] << 8) & mask);
        }
#endif
    } else {
        for (int x = 0; x < f->width; x++) {
            out[x] = hal_frame_pixel(f, x, y);
        }
    }
}

/* the sum of |a[x] - b[x]| over x < n (n <= 8192: the sum fits 32 bits) */
static uint32_t sad(const uint16_t *a, const uint16_t *b, int n)
{
    uint32_t lane[8] = {0}; /* blocks of 8 (a fixed count: in vectors), summed at the end */
    int x = 0;
    for (; x + 8 <= n; x += 8) {
        for (int k = 0; k < 8; k++) {
            uint16_t p = a[x + k], q = b[x + k];
            lane[k] += (uint32_t)(uint16_t)(p > q ? p - q : q - p);
        }
    }
    uint32_t s = 0;
    for (int k = 0; k < 8; k++) {
        s += lane[k];
    }
    for (; x < n; x++) {
        s += a[x] > b[x] ? (uint32_t)(a[x] - b[x]) : (uint32_t)(b[x] - a[x]);
    }
    return s;
}

/* Row y's differences (1 <= y < height): to the right within the row, and to the row
 * above (prev; read here unless have_prev) when the first is over limit (neither is
 * needed otherwise). True when both are. */
static bool noisy_row(const hal_frame *f, int y, double limit, uint16_t *cur, uint16_t *prev,
                      bool have_prev)
{
    read_row(f, y, cur);
    if (!((double)sad(cur + 1, cur, f->width - 1) > limit)) {
        return false;
    }
    if (!have_prev) {
        read_row(f, y - 1, prev);
    }
    return (double)sad(cur, prev, f->width - 1) > limit;
}

bool fw_frame_damaged(const hal_frame *f, int *row0, int *rows)
{
    enum { MAXW = 8192 };
    if (f == NULL || f->data == NULL || f->width < 2 || f->height < 2 || f->width > MAXW ||
        f->bit_depth < 1 || f->bit_depth > 16) {
        return false;
    }
    uint16_t a[MAXW], b[MAXW];
    double range = (double)((1u << f->bit_depth) - 1u) - (double)f->black_level;
    double limit = (range > 8 ? range : 8) / 8.0 * (double)(f->width - 1);
    /* A band is FW_FC_BAND_ROWS (4) consecutive noisy rows, and any 4 consecutive rows hold
     * one whose index is 3 mod 4: when none of those is noisy there is no band, and the
     * frame (every clean one) is done after reading a quarter of its rows (and the row
     * above each whose differences along it are large). Otherwise every row is judged, as the answer's row0 and the count of noisy
     * rows need. */
    bool any = false;
    for (int y = FW_FC_BAND_ROWS - 1; y < f->height && !any; y += FW_FC_BAND_ROWS) {
        any = noisy_row(f, y, limit, a, b, false);
    }
    if (!any) {
        return false;
    }
    uint16_t *prev = a, *cur = b;
    int run = 0, start = 0, noisy = 0, band0 = -1, band = 0;
    read_row(f, 0, prev);
    for (int y = 1; y < f->height; y++) {
        if (noisy_row(f, y, limit, cur, prev, true)) {
            noisy++;
            if (run++ == 0) {
                start = y;
            }
            if (run >= FW_FC_BAND_ROWS && band0 < 0) {
                band0 = start;
                band = run;
            }
        } else {
            run = 0;
        }
        uint16_t *t = prev;
        prev = cur;
        cur = t;
    }
    /* a band among rows that read as an image; a frame of noise throughout is not a
     * damaged transfer but no image at all, which the decoder's judgement refuses */
    if (band0 < 0 || 2 * noisy >= f->height) {
        return false;
    }
    if (row0 != NULL) {
        *row0 = band0;
    }
    if (rows != NULL) {
        *rows = band;
    }
    return true;
}

static bool same_sequence(const pde_pattern *a, const pde_pattern *b)
{
    return a->kind == PDE_PATTERN_PHASE && b->kind == PDE_PATTERN_PHASE && a->axis == b->axis &&
           a->period == b->period && a->steps == b->steps;
}

int fw_framecheck_begin(fw_framecheck *fc, const pde_pattern *patterns, int n, int width,
                        int height, int bit_depth, int proj_width, int proj_height)
{
    fw_ctx *ctx = fc->ctx;
    void *buf = fc->buf;
    size_t have = fc->buf_bytes;
    memset(fc, 0, sizeof *fc);
    fc->ctx = ctx;
    fc->buf = buf;
    fc->buf_bytes = have;
    fc->patterns = patterns;
    fc->npatterns = n > FW_FC_MAX_FRAMES ? FW_FC_MAX_FRAMES : n;
    fc->width = width;
    fc->height = height;
    fc->bit_depth = bit_depth;
    fc->proj_width = proj_width;
    fc->proj_height = proj_height;
    fc->white = fc->black = -1;
    fc->nphase = fc->nfirst = -1;
    int last = -1, first = -1;
    for (int k = 0; k < fc->npatterns; k++) {
        if (patterns[k].kind == PDE_PATTERN_WHITE) fc->white = k;
        if (patterns[k].kind == PDE_PATTERN_BLACK) fc->black = k;
        if (patterns[k].kind == PDE_PATTERN_PHASE) last = k;
    }
    /* the first phase sequence on the last one's axis that is not the last one: a
     * temporal set's (fine and cue) two pattern-free images at different times */
    for (int k = 0; last >= 0 && k < fc->npatterns; k++) {
        if (patterns[k].kind == PDE_PATTERN_PHASE && patterns[k].axis == patterns[last].axis &&
            !same_sequence(&patterns[k], &patterns[last])) {
            first = k;
            break;
        }
    }
    fc->temporal = first >= 0;
    bool refs = fc->white >= 0 && fc->black >= 0;
    if (last >= 0 && (refs || first >= 0) && width >= 16 && height >= 16) {
        fc->last_phase = patterns[last];
        fc->nphase = 0;
        if (first >= 0) {
            fc->first_phase = patterns[first];
            fc->nfirst = 0;
        }
    }
    fc->hw = width / 2;
    fc->hh = height / 2;
    size_t half = fc->nphase >= 0 ? (size_t)fc->hw * (size_t)fc->hh : 0;
    size_t nimg = refs && fc->nfirst >= 0 ? 3 : 2;
    size_t need = sizeof(uint16_t) * (size_t)fc->npatterns * FW_FC_GX * FW_FC_GY;
    need = (need + 15) / 16 * 16 + nimg * half * sizeof(float);
    if (ctx != NULL) {
        fc->buf = fw_ctx_scratch(ctx, FW_STAGE_SCAN, FW_CTX_SCAN_CHECK, need);
        fc->buf_bytes = fc->buf != NULL ? need : 0;
    } else if (need > fc->buf_bytes) {
        free(fc->buf);
        fc->buf = malloc(need);
        fc->buf_bytes = fc->buf != NULL ? need : 0;
    }
    if (fc->buf == NULL) {
        return FW_ENOMEM;
    }
    fc->samples = fc->buf;
    size_t off = (sizeof(uint16_t) * (size_t)fc->npatterns * FW_FC_GX * FW_FC_GY + 15) / 16 * 16;
    fc->first = half ? (float *)((char *)fc->buf + off) : NULL;
    fc->last = half ? fc->first + half : NULL;
    /* with references the first phase sequence gets its own image, else it is the first */
    fc->seq0 = half && fc->nfirst >= 0 ? (nimg == 3 ? fc->last + half : fc->first) : NULL;
    if (half) {
        memset(fc->first, 0, nimg * half * sizeof(float));
    }
    return 0;
}

void fw_framecheck_add(fw_framecheck *fc, const hal_frame *f, int k)
{
    if (fc->samples == NULL || k < 0 || k >= fc->npatterns || f->width != fc->width ||
        f->height != fc->height) {
        return;
    }
    uint16_t *s = fc->samples + (size_t)k * FW_FC_GX * FW_FC_GY;
    double sum = 0;
    for (int j = 0; j < FW_FC_GY; j++) {
        int y = (int)(((double)j + 0.5) * fc->height / FW_FC_GY);
        for (int i = 0; i < FW_FC_GX; i++) {
            int x = (int)(((double)i + 0.5) * fc->width / FW_FC_GX);
            s[j * FW_FC_GX + i] = hal_frame_pixel(f, x, y);
            sum += s[j * FW_FC_GX + i];
        }
    }
    fc->mean[k] = sum / (FW_FC_GX * FW_FC_GY);
    fc->fed[k] = true;
    const pde_pattern *p = &fc->patterns[k];
    float *img = NULL;
    float w = 1.0f;
    if (fc->nphase >= 0 && (k == fc->white || k == fc->black)) {
        img = fc->first;
    } else if (fc->nphase >= 0 && same_sequence(p, &fc->last_phase)) {
        img = fc->last;
        w = 2.0f / (float)p->steps;
        fc->nphase++;
    } else if (fc->nfirst >= 0 && same_sequence(p, &fc->first_phase)) {
        img = fc->seq0;
        w = 2.0f / (float)p->steps;
        fc->nfirst++;
    }
    if (img == NULL || fc->width > 8192) {
        return;
    }
    uint16_t r0[8192], r1[8192];
    for (int y = 0; y < fc->hh; y++) {
        read_row(f, 2 * y, r0);
        read_row(f, 2 * y + 1, r1);
        float *o = img + (size_t)y * (size_t)fc->hw;
        for (int x = 0; x < fc->hw; x++) {
            o[x] += w * 0.25f * (float)(r0[2 * x] + r0[2 * x + 1] + r1[2 * x] + r1[2 * x + 1]);
        }
    }
}

/* the pattern's mean light over the projector (0 black .. 1 white) */
static double mean_light(const fw_framecheck *fc, const pde_pattern *p)
{
    int n = p->axis == PDE_AXIS_Y && (p->kind == PDE_PATTERN_GRAY || p->kind == PDE_PATTERN_PHASE)
                ? fc->proj_height
                : fc->proj_width;
    if (n < 1) {
        return 0.5;
    }
    double s = 0;
    for (int c = 0; c < n; c++) {
        s += (double)pde_pattern_value(p, c);
    }
    return s / n;
}

int fw_framecheck_step(const fw_framecheck *fc)
{
    int n = fc->npatterns;
    if (n < 4) {
        return 0;
    }
    /* frames the decoder passes over (the other axis, never read) are left out of the
     * fit; with fewer than 4 frames read there is nothing to fit */
    double e[FW_FC_MAX_FRAMES];
    int nfed = 0;
    for (int k = 0; k < n; k++) {
        e[k] = mean_light(fc, &fc->patterns[k]);
        nfed += fc->fed[k] ? 1 : 0;
    }
    if (nfed < 4) {
        return 0;
    }
    double best = INFINITY, at0 = INFINITY;
    int best_s = 0;
    for (int s = -2; s <= 8 && s < n - 2; s++) {
        /* m_k = a + b e[k - s]; a blank projector (0) before the first pattern; frames
         * past the last pattern are not compared */
        double S = 0, Se = 0, Sm = 0, See = 0, Sem = 0;
        int cnt = 0;
        for (int k = 0; k < n; k++) {
            int j = k - s;
            if (j >= n || !fc->fed[k]) {
                continue;
            }
            double ej = j >= 0 ? e[j] : 0.0;
            S += 1;
            Se += ej;
            Sm += fc->mean[k];
            See += ej * ej;
            Sem += ej * fc->mean[k];
            cnt++;
        }
        double det = S * See - Se * Se;
        if (cnt < 3 || det <= 1e-12) {
            continue;
        }
        double b = (S * Sem - Se * Sm) / det, a = (Sm - b * Se) / S;
        double rss = 0;
        for (int k = 0; k < n; k++) {
            int j = k - s;
            if (j >= n || !fc->fed[k]) {
                continue;
            }
            double r = fc->mean[k] - a - b * (j >= 0 ? e[j] : 0.0);
            rss += r * r;
        }
        rss /= cnt;
        if (b <= 0) {
            continue; /* brighter where darker is asked for fits nothing */
        }
        if (s == 0) {
            at0 = rss;
        }
        if (rss < best) {
            best = rss;
            best_s = s;
        }
    }
    /* the lag must explain the frames (at least 90% of their variance) and fit 4 times
     * better than none; noise floor: a tenth of a DN in the means */
    double mu = 0, var = 0;
    for (int k = 0; k < n; k++) {
        mu += fc->fed[k] ? fc->mean[k] : 0.0;
    }
    mu /= nfed;
    for (int k = 0; k < n; k++) {
        var += fc->fed[k] ? (fc->mean[k] - mu) * (fc->mean[k] - mu) : 0.0;
    }
    var /= nfed;
    return best_s != 0 && best <= 0.1 * var && at0 > 4.0 * best + 0.01 ? best_s : 0;
}

static double gamma_mean(double g)
{
    double s = 0;
    for (int m = 0; m < 64; m++) {
        s += pow(0.5 * (1.0 + cos(2.0 * 3.14159265358979323846 * m / 64.0)), g);
    }
    return s / 64.0;
}

int fw_framecheck_gamma(const fw_framecheck *fc, double *gamma)
{
    if (fc->samples == NULL || fc->white < 0 || fc->black < 0 || !fc->fed[fc->white] ||
        !fc->fed[fc->black]) {
        return -1;
    }
    const int G = FW_FC_GX * FW_FC_GY;
    const uint16_t *W = fc->samples + (size_t)fc->white * G, *B = fc->samples + (size_t)fc->black * G;
    double maxv = (double)((1u << fc->bit_depth) - 1u);
    double num = 0, den = 0;
    int used = 0;
    for (int i = 0; i < G; i++) {
        double c = (double)W[i] - (double)B[i];
        if (c < 0.1 * maxv || W[i] > 0.9 * maxv) {
            continue;
        }
        double s = 0;
        int np = 0;
        for (int k = 0; k < fc->npatterns; k++) {
            if (fc->patterns[k].kind == PDE_PATTERN_PHASE && fc->fed[k]) {
                s += (double)fc->samples[(size_t)k * G + i] - (double)B[i];
                np++;
            }
        }
        if (np == 0) {
            return -1;
        }
        num += s / np;
        den += c;
        used++;
    }
    if (used < G / 20 || den <= 0) {
        return -1;
    }
    double r = num / den;
    /* gamma_mean falls from 1 (g = 0) through 1/2 (g = 1); bisect on 0.1..10 */
    double lo = 0.1, hi = 10;
    if (r >= gamma_mean(lo)) {
        *gamma = lo;
        return 0;
    }
    if (r <= gamma_mean(hi)) {
        *gamma = hi;
        return 0;
    }
    for (int it = 0; it < 50; it++) {
        double mid = 0.5 * (lo + hi);
        if (gamma_mean(mid) > r) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    *gamma = 0.5 * (lo + hi);
    return 0;
}

/* bilinear sample of img (hw x hh) at (x, y), clamped */
static double sample(const float *img, int w, int h, double x, double y)
{
    x = x < 0 ? 0 : (x > w - 1 ? w - 1 : x);
    y = y < 0 ? 0 : (y > h - 1 ? h - 1 : y);
    int x0 = (int)x, y0 = (int)y;
    int x1 = x0 + 1 < w ? x0 + 1 : x0, y1 = y0 + 1 < h ? y0 + 1 : y0;
    double ax = x - x0, ay = y - y0;
    return (1 - ay) * ((1 - ax) * img[(size_t)y0 * w + x0] + ax * img[(size_t)y0 * w + x1]) +
           ay * ((1 - ax) * img[(size_t)y1 * w + x0] + ax * img[(size_t)y1 * w + x1]);
}

/* sample's arithmetic where (x, y) and its right and lower neighbours are inside */
static inline double bilinear(const float *img, int w, double x, double y)
{
    int x0 = (int)x, y0 = (int)y;
    double ax = x - x0, ay = y - y0;
    const float *p = img + (size_t)y0 * w + x0;
    return (1 - ay) * ((1 - ax) * p[0] + ax * p[1]) + ay * ((1 - ax) * p[w] + ax * p[w + 1]);
}

int fw_framecheck_motion(const fw_framecheck *fc, double *dx, double *dy)
{
    bool refs = fc->white >= 0 && fc->black >= 0;
    if (fc->first == NULL || fc->nphase != fc->last_phase.steps ||
        (refs ? !fc->fed[fc->white] || !fc->fed[fc->black] : fc->nfirst != fc->first_phase.steps)) {
        return -1;
    }
    const int w = fc->hw, h = fc->hh;
    const float *A = fc->first, *L = fc->last;
    const double sat = 0.9 * 2.0 * (double)((1u << fc->bit_depth) - 1u);
    const int m = 8; /* border (half px) left out: the search's reach */
    /* integer search on every 4th half pixel, +-6 half px: each shift's sum over the
     * samples in the same order as one shift at a time, the 13 shifts of a row of the
     * search side by side (a sample's neighbours are read once) */
    enum { R = 6, NS = 2 * R + 1 };
    double best = INFINITY;
    int bx = 0, by = 0;
    for (int sy = -R; sy <= R; sy++) {
        double e[NS] = {0};
        for (int y = m; y < h - m; y += 4) {
            for (int x = m; x < w - m; x += 4) {
                const float *a = A + (size_t)(y - sy) * w + (x + R); /* a[-(sx + R)]: shift sx */
                const double l = (double)L[(size_t)y * w + x];
                for (int i = 0; i < NS; i++) {
                    double d = l - (double)a[-i];
                    e[i] += d * d;
                }
            }
        }
        for (int sx = -R; sx <= R; sx++) {
            if (e[sx + R] < best) {
                best = e[sx + R];
                bx = sx;
                by = sy;
            }
        }
    }
    /* Lucas-Kanade with a brightness gain and offset: L(x) = alpha A(x - d) + beta (the
     * phase frames' mean is an affine image of white + black only for a linear
     * projector; a gamma changes its gain) */
    double d0 = bx, d1 = by, al = 1.0, be = 0.0;
    for (int it = 0; it < 8; it++) {
        double M[4][5];
        /* the normal equations' sums, in registers: each summed over the pixels in the
         * same order as M[i][j] += J[i] J[j] (the same bits); the lower half mirrors the
         * upper (J[i] J[j] == J[j] J[i] exactly) */
        double s00 = 0, s01 = 0, s02 = 0, s03 = 0, s11 = 0, s12 = 0, s13 = 0, s22 = 0, s23 = 0,
               s33 = 0, q0 = 0, q1 = 0, q2 = 0, q3 = 0;
        /* every sample inside the image (the shift within the border, less one pixel for
         * the gradient and one for rounding): the bilinear samples without their clamps,
         * the same arithmetic */
        const bool inside = fabs(d0) <= m - 2 && fabs(d1) <= m - 2;
        for (int y = m; y < h - m; y++) {
            for (int x = m; x < w - m; x++) {
                double ax = x - d0, ay = y - d1;
                double a, gx, gy;
                if (inside) {
                    a = bilinear(A, w, ax, ay);
                    if (a > sat || A[(size_t)y * w + x] > sat) {
                        continue;
                    }
                    gx = 0.5 * (bilinear(A, w, ax + 1, ay) - bilinear(A, w, ax - 1, ay));
                    gy = 0.5 * (bilinear(A, w, ax, ay + 1) - bilinear(A, w, ax, ay - 1));
                } else {
                    a = sample(A, w, h, ax, ay);
                    if (a > sat || A[(size_t)y * w + x] > sat) {
                        continue;
                    }
                    gx = 0.5 * (sample(A, w, h, ax + 1, ay) - sample(A, w, h, ax - 1, ay));
                    gy = 0.5 * (sample(A, w, h, ax, ay + 1) - sample(A, w, h, ax, ay - 1));
                }
                double r = (double)L[(size_t)y * w + x] - al * a - be;
                /* r = -alpha g . delta + a dalpha + dbeta: J = (-alpha gx, -alpha gy, a, 1) */
                const double j0 = -al * gx, j1 = -al * gy, j2 = a, j3 = 1.0;
                s00 += j0 * j0;
                s01 += j0 * j1;
                s02 += j0 * j2;
                s03 += j0 * j3;
                q0 += j0 * r;
                s11 += j1 * j1;
                s12 += j1 * j2;
                s13 += j1 * j3;
                q1 += j1 * r;
                s22 += j2 * j2;
                s23 += j2 * j3;
                q2 += j2 * r;
                s33 += j3 * j3;
                q3 += j3 * r;
            }
        }
        const double rows[4][5] = {{s00, s01, s02, s03, q0},
                                   {s01, s11, s12, s13, q1},
                                   {s02, s12, s22, s23, q2},
                                   {s03, s13, s23, s33, q3}};
        memcpy(M, rows, sizeof M);
        /* Gauss-Jordan with partial pivoting on the 4 x 4 normal equations */
        for (int c = 0; c < 4; c++) {
            int piv = c;
            for (int r = c + 1; r < 4; r++) {
                if (fabs(M[r][c]) > fabs(M[piv][c])) {
                    piv = r;
                }
            }
            if (!(fabs(M[piv][c]) > 1e-9)) {
                return -1;
            }
            for (int j = 0; j < 5; j++) {
                double t = M[c][j];
                M[c][j] = M[piv][j];
                M[piv][j] = t;
            }
            for (int r = 0; r < 4; r++) {
                if (r != c) {
                    double f = M[r][c] / M[c][c];
                    for (int j = c; j < 5; j++) {
                        M[r][j] -= f * M[c][j];
                    }
                }
            }
        }
        double e0 = M[0][4] / M[0][0], e1 = M[1][4] / M[1][1];
        d0 += e0;
        d1 += e1;
        al += M[2][4] / M[2][2];
        be += M[3][4] / M[3][3];
        if (fabs(e0) + fabs(e1) < 1e-3) {
            break;
        }
    }
    *dx = 2.0 * d0;
    *dy = 2.0 * d1;
    return 0;
}

int fw_framecheck_dc_reject(const fw_framecheck *fc, double noise_dn, int32_t *x_q16,
                            uint8_t *status, uint32_t *rejected, uint32_t *compared)
{
    if (fc->seq0 == NULL || fc->nfirst != fc->first_phase.steps ||
        fc->nphase != fc->last_phase.steps) {
        return -1;
    }
    const int w = fc->width, h = fc->height, hw = fc->hw, hh = fc->hh;
    /* each image: 2 / N times the sum of N frames of 4 pixels, sigma noise / sqrt(N) */
    double sd = noise_dn * sqrt(1.0 / fc->first_phase.steps + 1.0 / fc->last_phase.steps);
    double floor_dn = FW_FC_DC_SIGMA * sd;
    const double rel = FW_FC_DC_REL;
    double sat = 0.9 * 2.0 * (double)((1u << fc->bit_depth) - 1u);
    uint32_t nrej = 0, ncmp = 0;
    for (int y = 0; y < h; y++) {
        int j = y / 2 < hh ? y / 2 : hh - 1;
        for (int x = 0; x < w; x++) {
            size_t i = (size_t)y * (size_t)w + (size_t)x;
            if (status[i] != PDE_SL_VALID) {
                continue;
            }
            int ii = x / 2 < hw ? x / 2 : hw - 1;
            double a = fc->seq0[(size_t)j * hw + ii], b = fc->last[(size_t)j * hw + ii];
            if (a > sat || b > sat) {
                continue;
            }
            ncmp++;
            if (fabs(a - b) > floor_dn + rel * 0.5 * (a + b)) {
                status[i] = PDE_SL_INCONSISTENT;
                x_q16[i] = PDE_SL_X_INVALID;
                nrej++;
            }
        }
    }
    if (rejected != NULL) {
        *rejected = nrej;
    }
    if (compared != NULL) {
        *compared = ncmp;
    }
    return 0;
}

void fw_framecheck_free(fw_framecheck *fc)
{
    if (fc->ctx == NULL) {
        free(fc->buf);
    }
    fc->buf = NULL;
    fc->buf_bytes = 0;
    fc->samples = NULL;
    fc->first = fc->last = fc->seq0 = NULL;
}
