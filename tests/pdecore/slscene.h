/*
 * Test scenes for the structured-light tests (test_sl, test_sl_fx, test_tri): a plane
 * seen through a camera-projector rig, with the projector coordinate of every camera
 * pixel computed exactly in double (this file's own lens formulas, not pdecore's), and
 * camera frames rendered from pattern.h's definitions: point-sampled projector pixels,
 * optionally a continuous phase, a Gaussian blur along the projector's x, noise from a
 * seeded generator, quantisation and saturation.
 */
#ifndef TESTS_SLSCENE_H
#define TESTS_SLSCENE_H

#include <stdlib.h>
#include <string.h>
#include <math.h>

#include "pdecore/pattern.h"
#include "pdecore/camera.h"
#include "pdecore/sl.h"
#include "pdecore/pdmath.h"

typedef struct scene {
    /* rig, in double */
    int cw, ch;                 /* camera size */
    double cfx, cfy, ccx, ccy, cdist[5];
    int pw, ph;                 /* projector size */
    double pfx, pfy, pcx, pcy, pdist[5];
    double R[9], t[3];
    /* plane n . X = dist (camera frame, mm) */
    double n[3], dist;
    /* shading in DN */
    int bits;
    double black, ambient, albedo;
    double blur;                /* Gaussian sigma along projector x, projector px (0: none) */
    double noise;               /* Gaussian noise sigma, DN (0: none) */
    int continuous;             /* phase evaluated at the continuous projector x */
    double gamma;               /* projector response v^gamma (1: linear) */
    double phase_gain;          /* continuous phase: amplitude factor (0 means 1) */
    /* a saturated disc: camera pixels within sat_r of (sat_x, sat_y) get albedo x 4 */
    double sat_x, sat_y, sat_r;
    /* called on every rendered frame k (values in DN) before it is packed, or NULL */
    void (*tamper)(const struct scene *s, int k, uint16_t *val);
    /* per camera pixel, filled by scene_truth */
    double *u, *v;              /* projector coordinates (distorted, pixels) */
    double *X;                  /* 3 per pixel, camera frame, mm */
    unsigned char *lit;         /* the pixel sees projector light */
} scene;

static inline void lens_distort_d(const double *k, double x, double y, double *xd, double *yd)
{
    double r2 = x * x + y * y;
    double rad = 1 + k[0] * r2 + k[1] * r2 * r2 + k[4] * r2 * r2 * r2;
    *xd = x * rad + 2 * k[2] * x * y + k[3] * (r2 + 2 * x * x);
    *yd = y * rad + k[2] * (r2 + 2 * y * y) + 2 * k[3] * x * y;
}

/* inverse of the distortion by Newton with a numerical Jacobian, in double */
static inline void lens_undistort_d(const double *k, double xd, double yd, double *x, double *y)
{
    double px = xd, py = yd;
    for (int it = 0; it < 100; it++) {
        double ax, ay, bx, by, cx, cy;
        lens_distort_d(k, px, py, &ax, &ay);
        double ex = ax - xd, ey = ay - yd;
        if (fabs(ex) < 1e-15 && fabs(ey) < 1e-15) {
            break;
        }
        const double h = 1e-7;
        lens_distort_d(k, px + h, py, &bx, &by);
        lens_distort_d(k, px, py + h, &cx, &cy);
        double j00 = (bx - ax) / h, j10 = (by - ay) / h, j01 = (cx - ax) / h, j11 = (cy - ay) / h;
        double det = j00 * j11 - j01 * j10;
        px -= (j11 * ex - j01 * ey) / det;
        py -= (-j10 * ex + j00 * ey) / det;
    }
    *x = px;
    *y = py;
}

/* The spec's example rig, scaled to a camera of cw x ch with the same field of view
 * times zoom (zoom > 1 narrows the view so that neighbouring pixels are less than a
 * projector column apart). */
static inline void scene_rig(scene *s, int cw, int ch, double zoom)
{
    memset(s, 0, sizeof *s);
    s->cw = cw;
    s->ch = ch;
    s->cfx = s->cfy = 1400.0 * cw / 1280.0 * zoom;
    s->ccx = (cw - 1) / 2.0;
    s->ccy = (ch - 1) / 2.0;
    s->pw = 1024;
    s->ph = 768;
    s->pfx = s->pfy = 1200.0;
    s->pcx = 511.5;
    s->pcy = 383.5;
    double a = 20.0 * M_PI / 180.0;
    double R[9] = {cos(a), 0, sin(a), 0, 1, 0, -sin(a), 0, cos(a)};
    memcpy(s->R, R, sizeof R);
    s->t[0] = -56.3816;
    s->t[1] = 0.0;
    s->t[2] = 20.5212;
    s->n[0] = 0;
    s->n[1] = 0;
    s->n[2] = 1;
    s->dist = 150;
    s->bits = 10;
    s->black = 16;
    s->ambient = 20;
    s->albedo = 700;
    s->gamma = 1;
}

/* realistic distortion on both lenses */
static inline void scene_distort(scene *s)
{
    const double c[5] = {-0.12, 0.08, 0.0008, -0.0005, -0.01};
    const double p[5] = {0.06, -0.04, -0.0006, 0.0004, 0.005};
    memcpy(s->cdist, c, sizeof c);
    memcpy(s->pdist, p, sizeof p);
}

/* tilt the plane by ax about x and ay about y (radians), through (0, 0, z0) */
static inline void scene_plane(scene *s, double ax, double ay, double z0)
{
    double nx = sin(ay) * cos(ax), ny = -sin(ax), nz = cos(ay) * cos(ax);
    s->n[0] = nx;
    s->n[1] = ny;
    s->n[2] = nz;
    s->dist = nz * z0;
}

static inline void scene_to_rig(const scene *s, pde_rig *rig)
{
    pde_lens *c = &rig->camera, *p = &rig->projector;
    c->width = s->cw;
    c->height = s->ch;
    c->fx = (pde_real)s->cfx;
    c->fy = (pde_real)s->cfy;
    c->cx = (pde_real)s->ccx;
    c->cy = (pde_real)s->ccy;
    p->width = s->pw;
    p->height = s->ph;
    p->fx = (pde_real)s->pfx;
    p->fy = (pde_real)s->pfy;
    p->cx = (pde_real)s->pcx;
    p->cy = (pde_real)s->pcy;
    for (int i = 0; i < 5; i++) {
        c->dist[i] = (pde_real)s->cdist[i];
        p->dist[i] = (pde_real)s->pdist[i];
    }
    for (int i = 0; i < 9; i++) {
        rig->R[i] = (pde_real)s->R[i];
    }
    for (int i = 0; i < 3; i++) {
        rig->t[i] = (pde_real)s->t[i];
    }
}

/* projector coordinates of a camera-frame point; 0 when behind the projector */
static inline int scene_project(const scene *s, const double X[3], double *u, double *v)
{
    double Xp[3];
    for (int i = 0; i < 3; i++) {
        Xp[i] = s->R[3 * i] * X[0] + s->R[3 * i + 1] * X[1] + s->R[3 * i + 2] * X[2] + s->t[i];
    }
    if (Xp[2] <= 0) {
        return 0;
    }
    double xd, yd;
    lens_distort_d(s->pdist, Xp[0] / Xp[2], Xp[1] / Xp[2], &xd, &yd);
    *u = s->pfx * xd + s->pcx;
    *v = s->pfy * yd + s->pcy;
    return 1;
}

/* the camera ray of pixel (i, j) (z = 1) */
static inline void scene_ray(const scene *s, double i, double j, double d[3])
{
    double x, y;
    lens_undistort_d(s->cdist, (i - s->ccx) / s->cfx, (j - s->ccy) / s->cfy, &x, &y);
    d[0] = x;
    d[1] = y;
    d[2] = 1;
}

static inline void scene_truth(scene *s)
{
    size_t n = (size_t)s->cw * s->ch;
    s->u = malloc(n * sizeof *s->u);
    s->v = malloc(n * sizeof *s->v);
    s->X = malloc(3 * n * sizeof *s->X);
    s->lit = malloc(n);
    for (int j = 0; j < s->ch; j++) {
        for (int i = 0; i < s->cw; i++) {
            size_t k = (size_t)j * s->cw + i;
            double d[3];
            scene_ray(s, i, j, d);
            double nd = s->n[0] * d[0] + s->n[1] * d[1] + s->n[2] * d[2];
            double z = s->dist / nd;
            for (int c = 0; c < 3; c++) {
                s->X[3 * k + c] = z * d[c];
            }
            double u = -1e9, v = -1e9;
            int ok = z > 0 && scene_project(s, &s->X[3 * k], &u, &v);
            s->u[k] = u;
            s->v[k] = v;
            s->lit[k] = ok && u >= -0.5 && u < s->pw - 0.5 && v >= -0.5 && v < s->ph - 0.5;
        }
    }
}

static inline void scene_free(scene *s)
{
    free(s->u);
    free(s->v);
    free(s->X);
    free(s->lit);
    s->u = s->v = s->X = NULL;
    s->lit = NULL;
}

/* the projector column that lights projector coordinate u */
static inline int scene_column(double u)
{
    return (int)floor(u + 0.5);
}

static inline double phi_gauss(double z)
{
    return 0.5 * erfc(-z / sqrt(2.0));
}

/* the pattern's linear light seen at projector coordinate u */
static inline double scene_pattern(const scene *s, const pde_pattern *p, double u, double v)
{
    if (p->kind == PDE_PATTERN_WHITE || p->kind == PDE_PATTERN_BLACK) {
        return p->kind == PDE_PATTERN_WHITE ? 1.0 : 0.0;
    }
    double c = p->axis == PDE_AXIS_X ? u : v;
    if (p->kind == PDE_PATTERN_PHASE && s->continuous) {
        double P = (double)p->period;
        double amp = s->blur > 0 ? exp(-2 * M_PI * M_PI * s->blur * s->blur / (P * P)) : 1.0;
        amp *= s->phase_gain > 0 ? s->phase_gain : 1.0;
        return 0.5 + 0.5 * amp * cos(2 * M_PI * (c + 0.5) / P - 2 * M_PI * p->step / p->steps);
    }
    if (s->blur <= 0 || p->axis != PDE_AXIS_X) {
        return (double)pde_pattern_value(p, scene_column(c));
    }
    /* pixelated projector blurred by a Gaussian along x */
    int c0 = (int)floor(c - 5 * s->blur), c1 = (int)ceil(c + 5 * s->blur);
    double acc = 0;
    for (int k = c0; k <= c1; k++) {
        int kk = k < 0 ? 0 : k >= s->pw ? s->pw - 1 : k;
        double w = phi_gauss((k + 0.5 - c) / s->blur) - phi_gauss((k - 0.5 - c) / s->blur);
        acc += w * (double)pde_pattern_value(p, kk);
    }
    return acc;
}

static inline double scene_gauss(uint64_t *st)
{
    double a, b;
    *st = *st * 6364136223846793005ULL + 1442695040888963407ULL;
    a = ((*st >> 11) + 0.5) / 9007199254740992.0;
    *st = *st * 6364136223846793005ULL + 1442695040888963407ULL;
    b = ((*st >> 11) + 0.5) / 9007199254740992.0;
    return sqrt(-2 * log(a)) * cos(2 * M_PI * b);
}

/* Renders pattern p into out[cw * ch] (values in DN). seed: noise stream. */
static inline void scene_render(const scene *s, const pde_pattern *p, uint16_t *out, uint64_t seed)
{
    uint64_t st = seed * 2654435761ULL + 12345;
    const double maxv = (double)((1 << s->bits) - 1);
    for (int j = 0; j < s->ch; j++) {
        for (int i = 0; i < s->cw; i++) {
            size_t k = (size_t)j * s->cw + i;
            double val = s->black + s->ambient;
            double alb = s->albedo;
            if (s->sat_r > 0 && hypot(i - s->sat_x, j - s->sat_y) < s->sat_r) {
                alb *= 4;
            }
            if (s->lit[k]) {
                double l = scene_pattern(s, p, s->u[k], s->v[k]);
                if (s->gamma != 1) {
                    l = pow(l, s->gamma);
                }
                val += alb * l;
            }
            if (s->noise > 0) {
                val += s->noise * scene_gauss(&st);
            }
            val = floor(val + 0.5);
            out[k] = (uint16_t)(val < 0 ? 0 : val > maxv ? maxv : val);
        }
    }
}

/* Packs values into a frame of the given format; buf must hold ch * stride bytes. */
static inline void scene_pack(const scene *s, const uint16_t *val, pde_sl_pixfmt fmt, int stride,
                       uint8_t *buf, pde_sl_frame *f)
{
    memset(buf, 0xA5, (size_t)s->ch * stride); /* padding garbage */
    for (int j = 0; j < s->ch; j++) {
        uint8_t *row = buf + (size_t)j * stride;
        for (int i = 0; i < s->cw; i++) {
            unsigned x = val[(size_t)j * s->cw + i];
            switch (fmt) {
            case PDE_SL_Y8: row[i] = (uint8_t)x; break;
            case PDE_SL_Y16:
                /* junk above bit_depth, which the decoder must mask off */
                x |= s->bits < 16 ? (0xBEEFu << s->bits) & 0xFFFFu : 0;
                row[2 * i] = (uint8_t)(x & 255);
                row[2 * i + 1] = (uint8_t)(x >> 8);
                break;
            case PDE_SL_Y10P: {
                uint8_t *g = row + (i / 4) * 5;
                if (i % 4 == 0) g[4] = 0;
                g[i % 4] = (uint8_t)(x >> 2);
                g[4] |= (uint8_t)((x & 3) << (2 * (i % 4)));
                break;
            }
            case PDE_SL_Y12P: {
                uint8_t *g = row + (i / 2) * 3;
                if (i % 2 == 0) g[2] = 0;
                g[i % 2] = (uint8_t)(x >> 4);
                g[2] |= (uint8_t)((x & 15) << (4 * (i % 2)));
                break;
            }
            case PDE_SL_YUYV:
                /* luma, then a chroma byte that changes from pixel to pixel (ignored) */
                row[2 * i] = (uint8_t)x;
                row[2 * i + 1] = (uint8_t)(i * 37 + j * 11);
                break;
            }
        }
    }
    f->data = buf;
    f->size = (size_t)s->ch * stride;
    f->width = s->cw;
    f->height = s->ch;
    f->stride = stride;
    f->format = fmt;
    f->bit_depth = s->bits;
}

/* a decoder configuration for a sequence on this scene, thresholds default */
static inline pde_sl_config scene_config(const scene *s, const pde_pattern *pats, int count)
{
    pde_sl_config c;
    memset(&c, 0, sizeof c);
    c.width = s->cw;
    c.height = s->ch;
    c.bit_depth = s->bits;
    c.proj_width = s->pw;
    c.proj_height = s->ph;
    c.patterns = pats;
    c.count = count;
    return c;
}

/* Builds a sequence: white, black, Gray x bits top..low (with inverses when inv),
 * phase x (period, steps; none when steps = 0). Returns the count. */
static inline int scene_sequence(pde_pattern *out, int pw, int low, int inv, double period, int steps)
{
    int k = 0, top = pde_pattern_gray_top_bit(pw);
    pde_pattern z;
    memset(&z, 0, sizeof z);
    out[k] = z;
    out[k++].kind = PDE_PATTERN_WHITE;
    out[k] = z;
    out[k++].kind = PDE_PATTERN_BLACK;
    for (int b = top; b >= low && low >= 0; b--) {
        for (int i = 0; i <= inv; i++) {
            out[k] = z;
            out[k].kind = PDE_PATTERN_GRAY;
            out[k].axis = PDE_AXIS_X;
            out[k].bit = b;
            out[k].inverted = i != 0;
            k++;
        }
    }
    for (int st = 0; st < steps; st++) {
        out[k] = z;
        out[k].kind = PDE_PATTERN_PHASE;
        out[k].axis = PDE_AXIS_X;
        out[k].period = (pde_real)period;
        out[k].steps = steps;
        out[k].step = st;
        k++;
    }
    return k;
}

#define SCENE_VERDICTS_DIFFER (-9999)

/* Decodes a sequence on the scene, streaming one rendered frame at a time in the given
 * format; shown[k] is the pattern actually projected for frame k (NULL: pats[k]), so a
 * test can swap or shift frames. Fills x_q16/mod16/status (fx) and xr/modr/statr
 * (pde_real path) when not NULL. Returns the first error of init or feed, else the
 * finish's verdict (0 or PDE_ECORRUPT; SCENE_VERDICTS_DIFFER if the paths disagree). */
static inline int scene_decode(const scene *s, const pde_sl_config *cfg, const pde_pattern *const *shown,
                        pde_sl_pixfmt fmt, uint64_t seed, int32_t *x_q16, uint16_t *mod16,
                        uint8_t *status, pde_real *xr, pde_real *modr, uint8_t *statr)
{
    size_t ws;
    int err = pde_sl_workspace_size(cfg, &ws);
    if (err) {
        return err;
    }
    void *work = malloc(ws);
    pde_sl_decoder *dec = malloc(sizeof *dec);
    err = pde_sl_init(dec, cfg, work, ws);
    size_t n = (size_t)s->cw * s->ch;
    uint16_t *val = malloc(n * sizeof *val);
    int stride = (int)pde_sl_row_bytes(fmt, s->cw) + 3;
    uint8_t *buf = malloc((size_t)s->ch * stride);
    for (int k = 0; k < cfg->count && !err; k++) {
        const pde_pattern *p = shown != NULL && shown[k] != NULL ? shown[k] : &cfg->patterns[k];
        pde_sl_frame f;
        scene_render(s, p, val, seed + (uint64_t)k);
        if (s->tamper != NULL) {
            s->tamper(s, k, val);
        }
        scene_pack(s, val, fmt, stride, buf, &f);
        err = pde_sl_feed(dec, &f, &cfg->patterns[k]);
    }
    if (!err) {
        /* both finishes read the same state; when both run, their verdicts must agree */
        int ef = x_q16 != NULL ? pde_sl_fx_finish(dec, x_q16, mod16, status) : 0;
        int er = xr != NULL ? pde_sl_finish(dec, xr, modr, statr) : 0;
        err = x_q16 != NULL ? ef : er;
        if (x_q16 != NULL && xr != NULL && ef != er) {
            err = SCENE_VERDICTS_DIFFER;
        }
    }
    free(buf);
    free(val);
    free(dec);
    free(work);
    return err;
}

#endif
