/*
 * The overlay and the history picture (fw/chart.h).
 */
#include "fw/status.h"
#include "fw/chart.h"
#include "pdecore/wound.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const uint8_t k_white[3] = {255, 255, 255}, k_black[3] = {20, 20, 20},
                     k_grey[3] = {120, 120, 120}, k_light[3] = {235, 235, 235},
                     k_yellow[3] = {255, 230, 0}, k_cyan[3] = {0, 230, 255},
                     k_blue[3] = {30, 90, 200}, k_green[3] = {20, 150, 60}, k_red[3] = {205, 30, 30},
                     k_magenta[3] = {230, 0, 200};

int fw_chart_overlay(fw_image *im, const fw_scan *s, const fw_measurement *m)
{
    int w = s->width, h = s->height;
    const uint8_t mid[3] = {128, 128, 128};
    if (fw_image_new(im, w, h, mid) != 0) {
        return FW_ENOMEM;
    }
    size_t n = (size_t)w * (size_t)h;
    uint16_t maxv = 1;
    for (size_t k = 0; s->white != NULL && k < n; k++) {
        maxv = s->white[k] > maxv ? s->white[k] : maxv;
    }
    double maxdepth = m->report.m.max_depth_mm > 0.1 ? m->report.m.max_depth_mm : 1.0;
    for (size_t k = 0; k < n; k++) {
        uint8_t *px = im->rgb + 3 * k;
        uint8_t g = s->white != NULL ? (uint8_t)(255.0 * s->white[k] / maxv) : 128;
        px[0] = px[1] = px[2] = g;
        if (m->mask != NULL && m->mask[k] == PDE_WOUND_INSIDE && isfinite(s->Z[k]) &&
            isfinite(m->lid_Z[k])) {
            uint8_t c[3];
            fw_depth_colour((s->Z[k] - m->lid_Z[k]) / maxdepth, c);
            for (int i = 0; i < 3; i++) {
                px[i] = (uint8_t)((px[i] + 2 * c[i]) / 3);
            }
        }
    }
    for (int i = 0; i < m->margin_n; i++) {
        int j = (i + 1) % m->margin_n;
        fw_image_line(im, m->margin[2 * i], m->margin[2 * i + 1], m->margin[2 * j],
                      m->margin[2 * j + 1], 2.5, k_yellow, 0);
    }
    if (m->has_aim) {
        fw_image_line(im, m->aim[0] - 12, m->aim[1], m->aim[0] + 12, m->aim[1], 2.5, k_cyan, 0);
        fw_image_line(im, m->aim[0], m->aim[1] - 12, m->aim[0], m->aim[1] + 12, 2.5, k_cyan, 0);
    }
    return 0;
}

/* the forecast margin on the latest overlay: the latest margin's pixels paired with their
 * lid points in the forecast's frame give an affine map frame -> pixels (least squares;
 * the wound is small against its distance from the camera), which draws the forecast
 * margin dashed. Returns 0, or -1 when the margin's points do not give the map. */
static int draw_forecast_margin(fw_image *im, const fw_scan *s, const fw_measurement *m,
                                const fw_forecast *f)
{
    double n[9] = {0}, bu[3] = {0}, bv[3] = {0};
    int got = 0;
    const pde_real *X = m->lid_X != NULL ? m->lid_X : s->X, *Y = m->lid_Y != NULL ? m->lid_Y : s->Y,
                   *Z = m->lid_Z != NULL ? m->lid_Z : s->Z;
    for (int i = 0; i < m->margin_n; i++) {
        double u = m->margin[2 * i], v = m->margin[2 * i + 1];
        long px = lround(u), py = lround(v);
        if (px < 0 || py < 0 || px >= s->width || py >= s->height) {
            continue;
        }
        size_t k = (size_t)py * (size_t)s->width + (size_t)px;
        if (!isfinite(X[k]) || !isfinite(Y[k]) || !isfinite(Z[k])) {
            continue;
        }
        double d[3] = {X[k] - f->centre[0], Y[k] - f->centre[1], Z[k] - f->centre[2]};
        double q[3] = {d[0] * f->e1[0] + d[1] * f->e1[1] + d[2] * f->e1[2],
                       d[0] * f->e2[0] + d[1] * f->e2[1] + d[2] * f->e2[2], 1};
        for (int a = 0; a < 3; a++) {
            for (int b = 0; b < 3; b++) {
                n[3 * a + b] += q[a] * q[b];
            }
            bu[a] += q[a] * u;
            bv[a] += q[a] * v;
        }
        got++;
    }
    /* Cramer's rule on the 3 x 3 normal equations */
    double det = n[0] * (n[4] * n[8] - n[5] * n[7]) - n[1] * (n[3] * n[8] - n[5] * n[6]) +
                 n[2] * (n[3] * n[7] - n[4] * n[6]);
    if (got < 6 || !(fabs(det) > 1e-12)) {
        return -1;
    }
    double cu[3], cv[3];
    for (int c = 0; c < 3; c++) {
        double t[9];
        memcpy(t, n, sizeof t);
        for (int r = 0; r < 3; r++) {
            t[3 * r + c] = bu[r];
        }
        cu[c] = (t[0] * (t[4] * t[8] - t[5] * t[7]) - t[1] * (t[3] * t[8] - t[5] * t[6]) +
                 t[2] * (t[3] * t[7] - t[4] * t[6])) / det;
        memcpy(t, n, sizeof t);
        for (int r = 0; r < 3; r++) {
            t[3 * r + c] = bv[r];
        }
        cv[c] = (t[0] * (t[4] * t[8] - t[5] * t[7]) - t[1] * (t[3] * t[8] - t[5] * t[6]) +
                 t[2] * (t[3] * t[7] - t[4] * t[6])) / det;
    }
    double u0 = 0, v0 = 0;
    for (int j = 0; j <= FW_FORECAST_SAMPLES; j++) {
        int jj = j % FW_FORECAST_SAMPLES;
        double th = 2 * M_PI * jj / FW_FORECAST_SAMPLES, x = f->r[jj] * cos(th), y = f->r[jj] * sin(th);
        double u = cu[0] * x + cu[1] * y + cu[2], v = cv[0] * x + cv[1] * y + cv[2];
        if (j > 0) {
            fw_image_line(im, u0, v0, u, v, 2.5, k_magenta, 7);
        }
        u0 = u;
        v0 = v;
    }
    return 0;
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

double fw_chart_mm_per_px(const fw_scan *s, const fw_measurement *m)
{
    int w = s->width;
    size_t n = (size_t)w * (size_t)s->height, got = 0, cap = 1u << 20;
    double *d = malloc(cap * sizeof *d);
    if (d == NULL) {
        return 0;
    }
    /* on the skin: the lid inside the margin (the bed's walls would stretch it) */
    const pde_real *X = m->lid_X != NULL ? m->lid_X : s->X, *Y = m->lid_Y != NULL ? m->lid_Y : s->Y,
                   *Z = m->lid_Z != NULL ? m->lid_Z : s->Z;
    for (size_t k = 0; k + 1 < n && got < cap; k++) {
        if ((int)(k % (size_t)w) + 1 >= w || (m->mask != NULL && m->mask[k] != PDE_WOUND_INSIDE)) {
            continue;
        }
        if (isfinite(Z[k]) && isfinite(Z[k + 1])) {
            double dx = X[k + 1] - X[k], dy = Y[k + 1] - Y[k], dz = Z[k + 1] - Z[k];
            d[got++] = sqrt(dx * dx + dy * dy + dz * dz);
        }
    }
    double r = 0;
    if (got > 10) {
        qsort(d, got, sizeof *d, cmp_d);
        r = d[got / 2];
    }
    free(d);
    return r;
}

void fw_chart_legend(fw_image *im, fw_font *f, int x, int y, int h, double max_depth_mm)
{
    int bw = 18, tw = fw_text_width(f, 14, 0, "00.0 mm") + 8;
    fw_image_shade(im, x - 6, y - 26, bw + tw + 14, h + 40, k_white, 0.85);
    fw_text(im, f, x - 2, y - 10, 14, 1, k_black, "depth");
    for (int j = 0; j < h; j++) {
        uint8_t c[3];
        fw_depth_colour(1.0 - (double)j / (h - 1), c);
        fw_image_rect(im, x, y + j, bw, 1, c);
    }
    double top = max_depth_mm > 0.1 ? max_depth_mm : 1.0;
    for (int i = 0; i <= 4; i++) {
        double v = top * (4 - i) / 4.0;
        int yy = y + (int)lround((h - 1) * i / 4.0);
        char t[32];
        snprintf(t, sizeof t, "%.1f mm", v);
        fw_image_rect(im, x + bw, yy, 4, 1, k_black);
        fw_text(im, f, x + bw + 6, yy + 5, 14, 0, k_black, t);
    }
}

void fw_chart_scale_bar(fw_image *im, fw_font *f, int x, int y, double px_per_mm)
{
    if (!(px_per_mm > 0) || !isfinite(px_per_mm)) {
        return;
    }
    double len = 10.0 * px_per_mm;
    fw_image_shade(im, x - 6, y - 24, (int)len + 12, 38, k_white, 0.85);
    fw_image_rect(im, x, y, (int)lround(len), 5, k_black);
    fw_image_rect(im, x, y - 6, 2, 11, k_black);
    fw_image_rect(im, x + (int)lround(len) - 2, y - 6, 2, 11, k_black);
    const char *t = "10 mm";
    fw_text(im, f, x + (int)(len / 2) - fw_text_width(f, 15, 1, t) / 2, y - 8, 15, 1, k_black, t);
}

/* ---- the history picture ------------------------------------------------------------------- */

#define W 1400
#define H 780

typedef struct axes {
    int x0, y0, x1, y1; /* plot box, pixels (y0 top) */
    double tmax, amax;  /* days, cm² */
} axes;

static double ax_x(const axes *a, double t)
{
    return a->x0 + (a->x1 - a->x0) * t / a->tmax;
}

static double ax_y(const axes *a, double v)
{
    return a->y1 - (a->y1 - a->y0) * v / a->amax;
}

static double nice_step(double range, int ticks)
{
    double raw = range / ticks, p = pow(10, floor(log10(raw)));
    double m = raw / p;
    return (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * p;
}

static void draw_chart(fw_image *im, fw_font *f, const fw_history *h, const axes *a)
{
    const fw_healing *g = &h->heal;
    const fw_heal_fit *fit = &g->area_fit;
    /* the band and the curve */
    if (fit->ok) {
        double tq = fw_heal_t95(fit->dof > 1 ? fit->dof : 1);
        for (int px = a->x0; px <= a->x1; px++) {
            double t = (px - a->x0) * a->tmax / (a->x1 - a->x0), dt = t - fit->t_mid;
            double k1 = dt > 0 ? fit->k_hi : fit->k_lo, k2 = dt > 0 ? fit->k_lo : fit->k_hi;
            double lo = exp(fit->ln_mid - tq * fit->ln_mid_sd - k1 * dt) / 100.0;
            double hi = exp(fit->ln_mid + tq * fit->ln_mid_sd - k2 * dt) / 100.0;
            int ylo = (int)lround(fmin(ax_y(a, lo), a->y1)), yhi = (int)lround(fmax(ax_y(a, fmin(hi, a->amax)), a->y0));
            const uint8_t band[3] = {150, 180, 235};
            fw_image_shade(im, px, yhi, 1, ylo - yhi, band, 0.45);
        }
        double px0 = 0, py0 = 0;
        for (int i = 0; i <= 200; i++) {
            double t = a->tmax * i / 200.0, v = exp(fit->ln_mid - fit->k * (t - fit->t_mid)) / 100.0;
            double px = ax_x(a, t), py = ax_y(a, fmin(v, a->amax));
            if (i > 0) {
                fw_image_line(im, px0, py0, px, py, 2.5, k_blue, 0);
            }
            px0 = px;
            py0 = py;
        }
    }
    /* axes, grid and ticks */
    fw_image_line(im, a->x0, a->y1, a->x1, a->y1, 1.5, k_black, 0);
    fw_image_line(im, a->x0, a->y0, a->x0, a->y1, 1.5, k_black, 0);
    double ys = nice_step(a->amax, 5);
    for (double v = 0; v <= a->amax + 1e-9; v += ys) {
        double y = ax_y(a, v);
        char t[32];
        snprintf(t, sizeof t, ys < 1 ? "%.1f" : "%.0f", v);
        fw_image_line(im, a->x0, y, a->x1, y, 1, k_light, 0);
        fw_text(im, f, a->x0 - 10 - fw_text_width(f, 15, 0, t), (int)y + 5, 15, 0, k_black, t);
    }
    double xs = a->tmax > 70 ? 14 : 7;
    for (double t = 0; t <= a->tmax + 1e-9; t += xs) {
        double x = ax_x(a, t);
        char s[32];
        snprintf(s, sizeof s, "%.0f", t);
        fw_image_line(im, x, a->y1, x, a->y1 + 6, 1.5, k_black, 0);
        fw_text(im, f, (int)x - fw_text_width(f, 15, 0, s) / 2, a->y1 + 24, 15, 0, k_black, s);
    }
    fw_text(im, f, (a->x0 + a->x1) / 2 - 90, a->y1 + 50, 16, 0, k_black, "days since the first visit");
    fw_text(im, f, a->x0 - 50, a->y0 - 16, 16, 0, k_black, "area (cm²)");
    /* the 4-week mark */
    const uint8_t *mc = g->on_track == 1 ? k_green : g->on_track == 0 ? k_red : k_grey;
    double x28 = ax_x(a, 28);
    fw_image_line(im, x28, a->y0, x28, a->y1, 2, mc, 6);
    char lab[128];
    if (isfinite(g->par_4wk_percent)) {
        snprintf(lab, sizeof lab, "4 weeks: PAR %.0f%%%s", g->par_4wk_percent,
                 g->on_track == 1 ? ", on track" : g->on_track == 0 ? ", NOT on track" : "");
    } else {
        snprintf(lab, sizeof lab, "4 weeks");
    }
    int lw = fw_text_width(f, 16, 1, lab);
    int lx = (int)x28 + 8 + lw < a->x1 ? (int)x28 + 8 : (int)x28 - 8 - lw;
    fw_image_shade(im, lx - 3, a->y0 + 4, lw + 6, 24, k_white, 0.85);
    fw_text(im, f, lx, a->y0 + 22, 16, 1, mc, lab);
    /* the rule's target: half the first area at 4 weeks (diabetic foot), 60% at 3 (venous) */
    if (h->wound.aetiology == FW_AET_DIABETIC_FOOT || h->wound.aetiology == FW_AET_VENOUS) {
        bool dfu = h->wound.aetiology == FW_AET_DIABETIC_FOOT;
        double day = dfu ? 28 : 21, frac = dfu ? 0.5 : 0.6;
        double y = ax_y(a, frac * h->visits[0].area_mm2 / 100.0), x = ax_x(a, day);
        fw_image_line(im, x - 30, y, x + 30, y, 2.5, mc, 0);
        fw_text(im, f, (int)x + 34, (int)y + 5, 14, 0, mc, dfu ? "target -50%" : "target -40% (3 wk)");
    }
    /* the visits, ±2 sd */
    for (int i = 0; i < h->n; i++) {
        double t = h->points[i].day, v = h->visits[i].area_mm2 / 100.0;
        double sd = isfinite(h->visits[i].area_sd) ? h->visits[i].area_sd / 100.0 : 0;
        double x = ax_x(a, t), y = ax_y(a, fmin(v, a->amax));
        fw_image_line(im, x, ax_y(a, v - 2 * sd), x, ax_y(a, fmin(v + 2 * sd, a->amax)), 2, k_black, 0);
        fw_image_disc(im, x, y, 6.5, k_black);
        fw_image_disc(im, x, y, 4, k_white);
    }
    /* the forecast: dashed from the latest visit to its area, with its band */
    const fw_forecast *fc = h->forecast;
    if (fc != NULL) {
        double x0 = ax_x(a, h->points[h->n - 1].day), y0 = ax_y(a, fmin(h->visits[h->n - 1].area_mm2 / 100.0, a->amax));
        double x = ax_x(a, fc->day), y = ax_y(a, fmin(fc->area_mm2 / 100.0, a->amax));
        fw_image_line(im, x0, y0, x, y, 2, k_magenta, 6);
        fw_image_line(im, x, ax_y(a, fc->area_lo / 100.0), x, ax_y(a, fmin(fc->area_hi / 100.0, a->amax)), 2,
                      k_magenta, 0);
        fw_image_disc(im, x, y, 6.5, k_magenta);
        fw_image_disc(im, x, y, 3.5, k_white);
    }
    /* the key */
    int ky = a->y1 + 80;
    fw_image_disc(im, a->x0 + 6, ky - 5, 6.5, k_black);
    fw_image_disc(im, a->x0 + 6, ky - 5, 4, k_white);
    fw_text(im, f, a->x0 + 18, ky, 15, 0, k_black, "visit (bar: ± 2 sd)");
    fw_image_rect(im, a->x0 + 190, ky - 6, 24, 4, k_blue);
    char kt[96];
    if (fit->ok) {
        snprintf(kt, sizeof kt, "fitted A0·exp(-k t), k = %.4f /day", fit->k);
    } else {
        snprintf(kt, sizeof kt, "fit: needs 3 visits");
    }
    fw_text(im, f, a->x0 + 220, ky, 15, 0, k_black, kt);
    const uint8_t band[3] = {150, 180, 235};
    fw_image_shade(im, a->x0 + 520, ky - 12, 24, 14, band, 0.6);
    fw_text(im, f, a->x0 + 550, ky, 15, 0, k_black, "95% band");
    if (fc != NULL) {
        char d[11];
        fw_date_format(fc->date, d);
        fw_image_disc(im, a->x0 + 6, ky + 21, 6.5, k_magenta);
        fw_image_disc(im, a->x0 + 6, ky + 21, 3.5, k_white);
        snprintf(kt, sizeof kt, "forecast %s from the margins' PDE model: %.2f cm² (95%%: %.2f–%.2f)", d,
                 fc->area_mm2 / 100, fc->area_lo / 100, fc->area_hi / 100);
        fw_text(im, f, a->x0 + 18, ky + 26, 15, 0, k_magenta, kt);
    }
}

int fw_chart_history_png(const char *path, const fw_history *h, const fw_scan *s,
                         const fw_measurement *m, const char *note, char *err, size_t errlen)
{
    fw_font *f = NULL;
    if (fw_font_open(&f, err, errlen) != 0) {
        return FW_EIO;
    }
    fw_image im;
    if (fw_image_new(&im, W, H, k_white) != 0) {
        fw_font_close(f);
        snprintf(err, errlen, "%s: out of memory", path);
        return FW_ENOMEM;
    }
    const fw_healing *g = &h->heal;
    const fw_visit *last = &h->visits[h->n - 1];
    char line[512], d[11];
    fw_date_format(fw_history_visit_day(last), d);
    snprintf(line, sizeof line, "Patient %s · wound %s · %s%s%s", last->patient, h->wound.wound,
             fw_aetiology_name(h->wound.aetiology), h->wound.site[0] ? " · " : "", h->wound.site);
    fw_text(&im, f, 24, 40, 26, 1, k_black, line);
    snprintf(line, sizeof line, "Latest visit %s (%d of %d, day %.0f): area %.2f cm², volume %.2f mL, "
             "max depth %.2f cm, length × width %.1f × %.1f cm",
             d, h->n, h->n, h->points[h->n - 1].day, last->area_mm2 / 100, last->volume_mm3 / 1000,
             last->max_depth_mm / 10, last->length_mm / 10, last->width_mm / 10);
    fw_text(&im, f, 24, 74, 18, 0, k_black, line);
    char par[96] = "—", k[128] = "k: needs 3 visits", clo[96] = "";
    if (isfinite(g->par_percent)) {
        snprintf(par, sizeof par, "%.1f%% ± %.1f", g->par_percent, g->par_sd);
    }
    if (g->area_fit.ok) {
        snprintf(k, sizeof k, "k %.4f /day (95%%: %.4f–%.4f)", g->area_fit.k, g->area_fit.k_lo, g->area_fit.k_hi);
    }
    if (isfinite(g->closure_day)) {
        char c0[11];
        fw_history_date(h, g->closure_day, c0);
        snprintf(clo, sizeof clo, " · closure expected %s", c0);
    }
    snprintf(line, sizeof line, "Area reduction since the first visit %s · %s%s", par, k, clo);
    fw_text(&im, f, 24, 104, 18, 1, k_black, line);
    if (g->flag != NULL) {
        fw_text(&im, f, 24, 132, 17, 1, k_red, g->flag);
    } else if (g->on_track == 1) {
        fw_text(&im, f, 24, 132, 17, 1, k_green,
                h->wound.aetiology == FW_AET_VENOUS
                    ? "On track: over 40% smaller by week 3 (venous; Phillips 2000)."
                    : "On track: over 50% smaller at 4 weeks (diabetic foot; Sheehan 2003).");
    }
    /* the overlay, cropped round the margin */
    int px0 = 24, py0 = 160, side = 560;
    fw_image ov;
    if (s != NULL && m != NULL && m->margin_n >= 3 && fw_chart_overlay(&ov, s, m) == 0) {
        bool drawn = h->forecast != NULL && draw_forecast_margin(&ov, s, m, h->forecast) == 0;
        double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
        for (int i = 0; i < m->margin_n; i++) {
            x0 = fmin(x0, m->margin[2 * i]);
            x1 = fmax(x1, m->margin[2 * i]);
            y0 = fmin(y0, m->margin[2 * i + 1]);
            y1 = fmax(y1, m->margin[2 * i + 1]);
        }
        double cs = fmin(fmax(x1 - x0, y1 - y0) * 1.7, fmin(ov.w, ov.h));
        int cx = (int)lround(0.5 * (x0 + x1) - cs / 2), cy = (int)lround(0.5 * (y0 + y1) - cs / 2);
        cx = cx < 0 ? 0 : cx + cs > ov.w ? ov.w - (int)cs : cx;
        cy = cy < 0 ? 0 : cy + cs > ov.h ? ov.h - (int)cs : cy;
        fw_image_blit(&im, px0, py0, side, side, &ov, cx, cy, (int)cs, (int)cs);
        fw_image_free(&ov);
        double mmpx = fw_chart_mm_per_px(s, m);
        fw_chart_legend(&im, f, px0 + side - 90, py0 + 40, 200, m->report.m.max_depth_mm);
        if (mmpx > 0) {
            fw_chart_scale_bar(&im, f, px0 + 20, py0 + side - 20, side / cs / mmpx);
        }
        fw_text(&im, f, px0, py0 + side + 24, 15, 0, k_grey,
                "latest capture; yellow: margin, colour: depth below the skin line");
        if (drawn) {
            char fd[11], t[96];
            fw_date_format(h->forecast->date, fd);
            snprintf(t, sizeof t, "dashed magenta: the forecast margin on %s", fd);
            fw_text(&im, f, px0, py0 + side + 46, 15, 0, k_magenta, t);
        }
    } else {
        fw_image_rect(&im, px0, py0, side, side, k_light);
        fw_text(&im, f, px0 + 20, py0 + side / 2, 17, 0, k_grey, note != NULL && note[0] ? note : "no overlay");
    }
    axes a = {700, 200, W - 40, H - 150, 0, 0};
    a.tmax = fmax(fmax(h->points[h->n - 1].day, h->forecast != NULL ? h->forecast->day : 0), 28.0) + 7.0;
    double amax = 0;
    for (int i = 0; i < h->n; i++) {
        double v = (h->visits[i].area_mm2 + 2 * (isfinite(h->visits[i].area_sd) ? h->visits[i].area_sd : 0)) / 100;
        amax = fmax(amax, v);
    }
    if (h->forecast != NULL && isfinite(h->forecast->area_hi)) {
        amax = fmax(amax, h->forecast->area_hi / 100);
    }
    a.amax = amax > 0 ? amax * 1.12 : 1;
    draw_chart(&im, f, h, &a);
    fw_font_close(f);
    int rc = fw_image_write_png(&im, path, err, errlen);
    fw_image_free(&im);
    return rc;
}
