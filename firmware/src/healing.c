/*
 * Healing over time (fw/healing.h, docs/healing.md).
 */
#include "fw/status.h"
#include "fw/healing.h"
#include "fw/store.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NMAX FW_HEAL_MAX_VISITS
#define THEIL_SEN_MAX 64
#define TUKEY_C 4.685
/* the least relative sd of a visit's figure in the healing fit (fw_heal_fit_log) */
#define HEAL_VISIT_VARIATION 0.01
#define INTERP_REACH_DAYS 14.0

double fw_heal_t95(double dof)
{
    static const double t[30] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
                                 2.201,  2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
                                 2.080,  2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042};
    if (!(dof >= 1)) {
        return t[0];
    }
    if (dof >= 30) {
        return 1.96 + 2.4 / dof; /* within 0.002 of the quantile beyond 30 */
    }
    int i = (int)floor(dof);
    double f = dof - i;
    return i >= 30 ? t[29] : (1 - f) * t[i - 1] + f * t[i < 30 ? i : 29];
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* median of a[0..n) (reorders a) */
static double median(double *a, int n)
{
    qsort(a, (size_t)n, sizeof *a, cmp_d);
    return n % 2 ? a[n / 2] : 0.5 * (a[n / 2 - 1] + a[n / 2]);
}

/* weighted least squares of y on t: slope b, weighted mean tm, ym; false when t is one day */
static bool wls(const double *t, const double *y, const double *w, int n, double *b, double *tm,
                double *ym, double *sw_out, double *stt_out)
{
    double sw = 0, st = 0, sy = 0;
    for (int i = 0; i < n; i++) {
        sw += w[i];
        st += w[i] * t[i];
        sy += w[i] * y[i];
    }
    if (!(sw > 0)) {
        return false;
    }
    *tm = st / sw;
    *ym = sy / sw;
    double stt = 0, sty = 0;
    for (int i = 0; i < n; i++) {
        stt += w[i] * (t[i] - *tm) * (t[i] - *tm);
        sty += w[i] * (t[i] - *tm) * (y[i] - *ym);
    }
    if (!(stt > 1e-12)) {
        return false;
    }
    *b = sty / stt;
    *sw_out = sw;
    *stt_out = stt;
    return true;
}

void fw_heal_fit_log(const double *tt, const double *yy, const double *sd, int n, fw_heal_fit *out)
{
    memset(out, 0, sizeof *out);
    out->k = out->k_sd = out->k_lo = out->k_hi = out->t_mid = out->ln_mid = out->ln_mid_sd = NAN;
    double t[NMAX], y[NMAX], s[NMAX], w[NMAX], r[NMAX];
    int m = 0;
    for (int i = 0; i < n && m < NMAX; i++) {
        if (isfinite(tt[i]) && isfinite(yy[i]) && yy[i] > 0) {
            t[m] = tt[i];
            y[m] = log(yy[i]);
            double rel = sd != NULL && isfinite(sd[i]) && sd[i] > 0 ? sd[i] / yy[i] : 0.01;
            /* a wound's size varies between visits by more than a good measurement's sd
             * (swelling, the limb's position, the week's own healing) */
            s[m] = fmax(rel, HEAL_VISIT_VARIATION);
            m++;
        }
    }
    out->used = m;
    if (m < 3) {
        return;
    }
    /* the start: Theil-Sen (the median of the pairwise slopes), robust to a third of
     * the points being wrong; least squares for long series */
    double b = 0, tm, ym, sw, stt;
    if (m <= THEIL_SEN_MAX) {
        double sl[THEIL_SEN_MAX * (THEIL_SEN_MAX - 1) / 2];
        int ns = 0;
        for (int i = 0; i < m; i++) {
            for (int j = i + 1; j < m; j++) {
                if (fabs(t[j] - t[i]) > 1e-9) {
                    sl[ns++] = (y[j] - y[i]) / (t[j] - t[i]);
                }
            }
        }
        if (ns == 0) {
            return;
        }
        b = median(sl, ns);
    } else {
        for (int i = 0; i < m; i++) {
            w[i] = 1;
        }
        if (!wls(t, y, w, m, &b, &tm, &ym, &sw, &stt)) {
            return;
        }
    }
    for (int i = 0; i < m; i++) {
        r[i] = y[i] - b * t[i];
    }
    double a = median(r, m);
    /* the noise floor of the residuals' scale: the visits' own relative sd */
    for (int i = 0; i < m; i++) {
        r[i] = s[i];
    }
    double sfloor = median(r, m);
    for (int it = 0; it < 30; it++) {
        double ab[NMAX];
        for (int i = 0; i < m; i++) {
            r[i] = y[i] - (a + b * t[i]);
            ab[i] = fabs(r[i]);
        }
        double scale = fmax(1.4826 * median(ab, m), sfloor);
        for (int i = 0; i < m; i++) {
            double u = r[i] / (TUKEY_C * scale);
            w[i] = fabs(u) < 1 ? (1 - u * u) * (1 - u * u) : 0;
        }
        double nb;
        if (!wls(t, y, w, m, &nb, &tm, &ym, &sw, &stt)) {
            return;
        }
        double na = ym - nb * tm;
        bool done = fabs(nb - b) < 1e-12 && fabs(na - a) < 1e-12;
        a = na;
        b = nb;
        if (done) {
            break;
        }
    }
    if (!wls(t, y, w, m, &b, &tm, &ym, &sw, &stt)) {
        return;
    }
    /* the spread: residual scatter (with n_eff - 2 degrees of freedom) or, when larger,
     * the visits' own sd propagated through the weights */
    double neff = 0, rss = 0, sww = 0, meas_b = 0, meas_a = 0;
    for (int i = 0; i < m; i++) {
        double ri = y[i] - (ym + b * (t[i] - tm));
        neff += w[i];
        rss += w[i] * ri * ri;
        sww += w[i] * w[i];
        meas_b += w[i] * w[i] * (t[i] - tm) * (t[i] - tm) * s[i] * s[i];
        meas_a += w[i] * w[i] * s[i] * s[i];
        out->outliers += w[i] < 0.5;
    }
    double dof = neff - 2;
    double se_b = 0, se_a = 0;
    if (dof > 0.5) {
        double sigma2 = rss / dof;
        se_b = sqrt(sigma2 / stt);
        se_a = sqrt(sigma2 / sw);
    }
    se_b = fmax(se_b, sqrt(meas_b) / stt);
    se_a = fmax(se_a, sqrt(meas_a) / sw);
    double tq = fw_heal_t95(dof > 1 ? dof : 1);
    out->ok = true;
    out->k = -b;
    out->k_sd = se_b;
    out->k_lo = -b - tq * se_b;
    out->k_hi = -b + tq * se_b;
    out->t_mid = tm;
    out->ln_mid = ym;
    out->ln_mid_sd = se_a;
    out->dof = dof;
    (void)sww;
}

bool fw_heal_interpolate(const double *t, const double *y, const double *sd, int n, double d,
                         double *val, double *val_sd)
{
    for (int i = 0; i < n; i++) {
        if (fabs(t[i] - d) < 1e-9) {
            *val = y[i];
            *val_sd = sd != NULL && isfinite(sd[i]) ? sd[i] : 0;
            return true;
        }
    }
    for (int i = 0; i + 1 < n; i++) {
        if (t[i] < d && t[i + 1] > d && d - t[i] <= INTERP_REACH_DAYS &&
            t[i + 1] - d <= INTERP_REACH_DAYS) {
            double f = (d - t[i]) / (t[i + 1] - t[i]);
            double s0 = sd != NULL && isfinite(sd[i]) ? sd[i] : 0;
            double s1 = sd != NULL && isfinite(sd[i + 1]) ? sd[i + 1] : 0;
            *val = (1 - f) * y[i] + f * y[i + 1];
            *val_sd = sqrt((1 - f) * (1 - f) * s0 * s0 + f * f * s1 * s1);
            return true;
        }
    }
    return false;
}

/* PAR = 100 (1 - A/A0) and its sd */
static void par(double a0, double s0, double a, double s, double *p, double *ps)
{
    if (!(a0 > 0)) {
        *p = *ps = NAN;
        return;
    }
    *p = 100.0 * (1.0 - a / a0);
    *ps = 100.0 / a0 * sqrt(s * s + (a / a0) * (a / a0) * s0 * s0);
}

static double sd_or(double sd, double v)
{
    return isfinite(sd) && sd > 0 ? sd : 0.01 * fabs(v);
}

int fw_healing_compute(const fw_heal_point *v, int n, int aetiology, fw_healing *o)
{
    memset(o, 0, sizeof *o);
    double *nan_fields[] = {&o->par_percent, &o->par_sd, &o->par_last_percent, &o->par_last_sd,
                            &o->par_4wk_percent, &o->par_4wk_sd, &o->par_3wk_percent, &o->par_3wk_sd,
                            &o->gilman_mm_per_day, &o->gilman_sd, &o->closure_day, &o->closure_lo,
                            &o->closure_hi, &o->volume_par_percent, &o->volume_par_sd};
    for (size_t i = 0; i < sizeof nan_fields / sizeof nan_fields[0]; i++) {
        *nan_fields[i] = NAN;
    }
    o->on_track = -1;
    fw_heal_fit_log(NULL, NULL, NULL, 0, &o->area_fit);
    o->volume_fit = o->area_fit;
    if (n < 0 || n > NMAX || (n > 0 && v == NULL)) {
        return FW_EINVAL;
    }
    double t[NMAX], A[NMAX], As[NMAX], V[NMAX], Vs[NMAX];
    for (int i = 0; i < n; i++) {
        const fw_heal_point *p = &v[i];
        if (!isfinite(p->day) || !isfinite(p->area_mm2) || p->area_mm2 < 0 ||
            !isfinite(p->volume_mm3) || p->volume_mm3 < 0 || !isfinite(p->perimeter_mm) ||
            p->perimeter_mm < 0 || (i > 0 && p->day < v[i - 1].day)) {
            return FW_EINVAL;
        }
        t[i] = p->day;
        A[i] = p->area_mm2;
        As[i] = sd_or(p->area_sd, p->area_mm2);
        V[i] = p->volume_mm3;
        Vs[i] = sd_or(p->volume_sd, p->volume_mm3);
    }
    o->n = n;
    if (n < 2) {
        return 0;
    }
    int l = n - 1;
    par(A[0], As[0], A[l], As[l], &o->par_percent, &o->par_sd);
    par(A[l - 1], As[l - 1], A[l], As[l], &o->par_last_percent, &o->par_last_sd);
    par(V[0], Vs[0], V[l], Vs[l], &o->volume_par_percent, &o->volume_par_sd);
    double a, s;
    if (fw_heal_interpolate(t, A, As, n, t[0] + 28.0, &a, &s)) {
        par(A[0], As[0], a, s, &o->par_4wk_percent, &o->par_4wk_sd);
    }
    if (fw_heal_interpolate(t, A, As, n, t[0] + 21.0, &a, &s)) {
        par(A[0], As[0], a, s, &o->par_3wk_percent, &o->par_3wk_sd);
    }
    if (aetiology == FW_AET_DIABETIC_FOOT) {
        o->rule = "diabetic foot: PAR at 4 weeks >= 50% (Sheehan 2003)";
        if (isfinite(o->par_4wk_percent)) {
            o->on_track = o->par_4wk_percent >= 50.0;
            o->flag = o->on_track ? NULL
                                  : "under 50% area reduction at 4 weeks: not on track to heal by 12 "
                                    "weeks; review the plan (Sheehan 2003)";
        }
    } else if (aetiology == FW_AET_VENOUS) {
        o->rule = "venous: PAR by week 3 >= 40% (Phillips 2000); the 4-week change predicts healing "
                  "by 24 weeks (Kantor & Margolis 2000)";
        if (isfinite(o->par_3wk_percent)) {
            o->on_track = o->par_3wk_percent >= 40.0;
            o->flag = o->on_track ? NULL
                                  : "under 40% area reduction by week 3: unlikely to heal on this plan; "
                                    "review it (Phillips 2000; Kantor & Margolis 2000)";
        }
    }
    /* Gilman: first to last visit */
    double dt = t[l] - t[0], P = 0.5 * (v[0].perimeter_mm + v[l].perimeter_mm);
    if (dt > 0 && P > 0) {
        double dA = A[0] - A[l];
        o->gilman_mm_per_day = dA / P / dt;
        double sp0 = sd_or(v[0].perimeter_sd, v[0].perimeter_mm);
        double sp1 = sd_or(v[l].perimeter_sd, v[l].perimeter_mm);
        double dp = -dA / (P * P * dt) * 0.5;
        o->gilman_sd = sqrt((As[0] * As[0] + As[l] * As[l]) / (P * P * dt * dt) +
                            dp * dp * (sp0 * sp0 + sp1 * sp1));
    }
    fw_heal_fit_log(t, A, As, n, &o->area_fit);
    fw_heal_fit_log(t, V, Vs, n, &o->volume_fit);
    /* closure: ln(0.02 A0) reached by ln A(t) = ln_mid - k (t - t_mid) */
    const fw_heal_fit *f = &o->area_fit;
    if (f->ok && f->k > 0 && A[0] > 0) {
        double gap = f->ln_mid - log(FW_HEAL_CLOSURE_FRACTION * A[0]);
        double tq = fw_heal_t95(f->dof > 1 ? f->dof : 1);
        o->closure_day = f->t_mid + gap / f->k;
        o->closure_lo = f->t_mid + (gap - tq * f->ln_mid_sd) / f->k_hi;
        o->closure_hi = f->k_lo > 0 ? f->t_mid + (gap + tq * f->ln_mid_sd) / f->k_lo : NAN;
    }
    return 0;
}
