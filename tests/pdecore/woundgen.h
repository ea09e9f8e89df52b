/* Analytic wounds seen by a pinhole camera, for the model's tests and benchmark: a
 * cavity (half-ellipsoid, bowl, flat-bottomed plateau) below a plane or a cylindrical
 * limb, its margin on the skin, the camera 150 mm away looking at it (optionally
 * tilted), one lid and one bed point per pixel, depth noise along the rays; and the
 * true area and volume. Test code (libm, double). */
#ifndef WOUNDSCAN_TEST_WOUNDGEN_H
#define WOUNDSCAN_TEST_WOUNDGEN_H

#include <math.h>
#include <stdint.h>
#include "pdecore/pde.h"

enum { SKIN_PLANE = 0, SKIN_CYLINDER = 1 };
enum { BED_ELLIPSOID = 0, BED_BOWL = 1, BED_PLATEAU = 2 };

typedef struct wound {
    int skin, bed;
    double A, B, C;   /* semi-axes (arc length on the skin) and depth, mm */
    double Rc;        /* limb radius (cylinder along the wound's y axis) */
    double slope;     /* bowl: depth C (1 - rho^2) (1 + slope s / A) */
    double power;     /* plateau: depth C (1 - rho^(2 power)) */
    double wobble;    /* margin radius (1 + wobble cos 3 phi) in the (s/A, y/B) disc */
    double tilt;      /* view tilt about the camera's x axis, rad */
    double noise;     /* depth noise along the ray, sd, mm */
    unsigned seed;
    /* an off-centre pocket added to the depth inside the margin: pd e^{-|q - p|^2 / pr^2}
     * at (ps, py) (arc length, mm), tapered to 0 at the margin by (1 - rho^2) */
    double pd, ps, py, pr;
} wound;

#define WOUND_DIST 150.0 /* camera to wound, mm */

/* wound frame (z towards the camera) -> camera frame (z forward): p_c = R p_w + (0,0,DIST) */
static void w2c(const wound *w, const double pw[3], double pc[3])
{
    const double c = cos(w->tilt), s = sin(w->tilt);
    const double b[3] = {pw[0], -pw[1], -pw[2]};
    pc[0] = b[0];
    pc[1] = c * b[1] - s * b[2];
    pc[2] = s * b[1] + c * b[2] + WOUND_DIST;
}

static void c2w_dir(const wound *w, const double dc[3], double dw[3])
{
    const double c = cos(w->tilt), s = sin(w->tilt);
    const double b1 = c * dc[1] + s * dc[2], b2 = -s * dc[1] + c * dc[2];
    dw[0] = dc[0];
    dw[1] = -b1;
    dw[2] = -b2;
}

/* surface coordinates (s, y) and depth below the skin of a wound-frame point */
static void skin_coords(const wound *w, const double p[3], double *s, double *y, double *del)
{
    if (w->skin == SKIN_PLANE) {
        *s = p[0];
        *y = p[1];
        *del = -p[2];
    } else {
        const double zc = p[2] + w->Rc;
        *s = w->Rc * atan2(p[0], zc);
        *y = p[1];
        *del = w->Rc - sqrt(p[0] * p[0] + zc * zc);
    }
}

static void skin_point(const wound *w, double s, double y, double p[3])
{
    if (w->skin == SKIN_PLANE) {
        p[0] = s;
        p[1] = y;
        p[2] = 0;
    } else {
        p[0] = w->Rc * sin(s / w->Rc);
        p[1] = y;
        p[2] = w->Rc * cos(s / w->Rc) - w->Rc;
    }
}

static double rho_of(const wound *w, double s, double y)
{
    const double f = 1 + w->wobble * cos(3 * atan2(y / w->B, s / w->A));
    return hypot(s / w->A, y / w->B) / f;
}

static double depth_at(const wound *w, double s, double y)
{
    const double r = rho_of(w, s, y);
    if (r >= 1) {
        return 0;
    }
    const double pocket = w->pd == 0 ? 0 : w->pd * (1 - r * r) *
        exp(-((s - w->ps) * (s - w->ps) + (y - w->py) * (y - w->py)) / (w->pr * w->pr));
    switch (w->bed) {
    case BED_ELLIPSOID:
        return w->C * sqrt(1 - r * r) + pocket;
    case BED_BOWL:
        return w->C * (1 - r * r) * (1 + w->slope * s / w->A) + pocket;
    default:
        return w->C * (1 - pow(r * r, w->power)) + pocket;
    }
}

static void margin_point(const wound *w, double phi, double p[3])
{
    const double f = 1 + w->wobble * cos(3 * phi);
    skin_point(w, w->A * f * cos(phi), w->B * f * sin(phi), p);
}

static double gauss(unsigned *st)
{
    *st = *st * 1664525u + 1013904223u;
    const double u1 = ((*st >> 8) + 0.5) / 16777216.0;
    *st = *st * 1664525u + 1013904223u;
    const double u2 = ((*st >> 8) + 0.5) / 16777216.0;
    return sqrt(-2 * log(u1)) * cos(2 * M_PI * u2);
}

/* the true area and volume (analytic, or the midpoint rule on quad x quad cells in (s, y)) */
static double true_area(const wound *w)
{
    if (w->wobble == 0) {
        return M_PI * w->A * w->B;
    }
    double sum = 0;
    for (int k = 0; k < 4096; k++) {
        const double f = 1 + w->wobble * cos(3 * 2 * M_PI * (k + 0.5) / 4096);
        sum += 0.5 * f * f;
    }
    return sum * 2 * M_PI / 4096 * w->A * w->B;
}

static double true_volume(const wound *w, int quad)
{
    const double pab = M_PI * w->A * w->B;
    if (w->wobble == 0 && w->pd == 0) {
        const double k = w->power;
        switch (w->bed) {
        case BED_ELLIPSOID: /* int d - d^2 / (2 Rc) */
            return 2 * pab * w->C / 3 - (w->skin == SKIN_CYLINDER ? pab * w->C * w->C / (4 * w->Rc) : 0);
        case BED_BOWL:
            if (w->skin == SKIN_PLANE) {
                return pab * w->C / 2;
            }
            break;
        default:
            if (w->skin == SKIN_PLANE) {
                return pab * w->C * k / (k + 1);
            }
        }
    }
    const int n = quad;
    const double f = 1 + fabs(w->wobble);
    const double hs = 2 * w->A * f / n, hy = 2 * w->B * f / n;
    double sum = 0;
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            const double d = depth_at(w, -w->A * f + (i + 0.5) * hs, -w->B * f + (j + 0.5) * hy);
            sum += w->skin == SKIN_PLANE ? d : d - d * d / (2 * w->Rc);
        }
    }
    return sum * hs * hy;
}

/* ray (wound-frame origin O, direction D) against the skin: the parameter of the first
 * crossing from the camera side, or -1 */
static double skin_hit(const wound *w, const double O[3], const double D[3])
{
    if (w->skin == SKIN_PLANE) {
        return D[2] < 0 ? -O[2] / D[2] : -1;
    }
    /* x^2 + (z + Rc)^2 = Rc^2 */
    const double oz = O[2] + w->Rc;
    const double a = D[0] * D[0] + D[2] * D[2], b = 2 * (O[0] * D[0] + oz * D[2]);
    const double c = O[0] * O[0] + oz * oz - w->Rc * w->Rc;
    const double disc = b * b - 4 * a * c;
    return disc < 0 ? -1 : (-b - sqrt(disc)) / (2 * a);
}

/* The image box of the margin, plus 2 px, for focal length fpx (px), principal point at
 * the centre of a 1280 x 800 sensor. */
static void wound_window(const wound *w, double fpx, int *x0, int *y0, int *ww, int *wh)
{
    double lo[2] = {1e9, 1e9}, hi[2] = {-1e9, -1e9};
    for (int k = 0; k < 720; k++) {
        double p[3], pc[3];
        margin_point(w, 2 * M_PI * k / 720, p);
        w2c(w, p, pc);
        const double u = fpx * pc[0] / pc[2] + 639.5, v = fpx * pc[1] / pc[2] + 399.5;
        lo[0] = fmin(lo[0], u);
        hi[0] = fmax(hi[0], u);
        lo[1] = fmin(lo[1], v);
        hi[1] = fmax(hi[1], v);
    }
    *x0 = (int)floor(lo[0]) - 2;
    *y0 = (int)floor(lo[1]) - 2;
    *ww = (int)ceil(hi[0]) + 3 - *x0;
    *wh = (int)ceil(hi[1]) + 3 - *y0;
}

/* Renders the window: for each pixel the lid (skin) and bed points on its ray (camera
 * frame, interleaved XYZ, NaN where there is none) and mask 2 where the lid point is
 * inside the margin, 0 elsewhere. The bed is found by marching down the ray in steps of
 * march mm, then bisection. Returns the pixels inside. */
static int wound_render(const wound *w, double fpx, int x0, int y0, int ww, int wh,
                        double march, pde_real *lid, pde_real *bed, uint8_t *mask)
{
    const double cx = 639.5, cy = 399.5;
    unsigned st = w->seed * 2654435761u + 12345u;
    double Ow[3];
    { /* the camera centre in the wound frame: the inverse of w2c */
        const double c = cos(w->tilt), sn = sin(w->tilt), q2 = -WOUND_DIST;
        Ow[0] = 0;
        Ow[1] = -(sn * q2);
        Ow[2] = -(c * q2);
    }
    int inside = 0;
    const double dmax = w->C * (1 + fabs(w->slope)) + w->pd + 1;
    for (int j = 0; j < wh; j++) {
        for (int i = 0; i < ww; i++) {
            const int o = j * ww + i;
            const double dc[3] = {(x0 + i - cx) / fpx, (y0 + j - cy) / fpx, 1};
            double Dw[3], p[3], sc, yc, del;
            c2w_dir(w, dc, Dw);
            mask[o] = 0;
            for (int c = 0; c < 3; c++) {
                lid[3 * o + c] = bed[3 * o + c] = (pde_real)NAN;
            }
            const double t0 = skin_hit(w, Ow, Dw);
            if (t0 <= 0) {
                continue;
            }
            for (int c = 0; c < 3; c++) {
                p[c] = Ow[c] + t0 * Dw[c];
            }
            skin_coords(w, p, &sc, &yc, &del);
            if (rho_of(w, sc, yc) >= 1) {
                continue;
            }
            mask[o] = 2;
            inside++;
            for (int c = 0; c < 3; c++) {
                lid[3 * o + c] = (pde_real)(dc[c] * t0);
            }
            /* march down the ray to the bed: f = depth below the skin - bed depth */
            double ta = t0, t = t0;
            for (int k = 1; k < 100000; k++) {
                t = t0 + march * k;
                for (int c = 0; c < 3; c++) {
                    p[c] = Ow[c] + t * Dw[c];
                }
                skin_coords(w, p, &sc, &yc, &del);
                if (del - depth_at(w, sc, yc) >= 0 || del > dmax) {
                    break;
                }
                ta = t;
            }
            double tb = t;
            for (double span = march; span > 1e-7; span *= 0.5) { /* bracket to 0.1 nm */
                const double tm = 0.5 * (ta + tb);
                for (int c = 0; c < 3; c++) {
                    p[c] = Ow[c] + tm * Dw[c];
                }
                skin_coords(w, p, &sc, &yc, &del);
                if (del - depth_at(w, sc, yc) < 0) {
                    ta = tm;
                } else {
                    tb = tm;
                }
            }
            const double tr = 0.5 * (ta + tb) + (w->noise > 0 ? w->noise * gauss(&st) : 0);
            for (int c = 0; c < 3; c++) {
                bed[3 * o + c] = (pde_real)(dc[c] * tr);
            }
        }
    }
    return inside;
}

/* K margin points (camera frame), in the margin's own order or reversed. */
static void wound_margin(const wound *w, int K, int reverse, pde_real *xyz)
{
    for (int k = 0; k < K; k++) {
        double pw[3], pc[3];
        margin_point(w, 2 * M_PI * (reverse ? K - 1 - k : k) / K, pw);
        w2c(w, pw, pc);
        for (int c = 0; c < 3; c++) {
            xyz[3 * k + c] = (pde_real)pc[c];
        }
    }
}

#endif
