/*
 * Healing over time: pure functions over one wound's visits (docs/healing.md defines
 * every figure; docs/measurements.md the history's keys).
 *
 *   PAR           percentage area reduction 100 (A0 - At) / A0 since the first visit,
 *                 and since the previous one;
 *   PAR at 4 wk   the area at day 28 interpolated linearly between the two visits around
 *                 it (each within 14 days of day 28), and the same at day 21; flags:
 *                 diabetic foot, PAR at 4 weeks < 50% (Sheehan 2003): not on track to
 *                 heal by 12 weeks; venous, PAR at 3 weeks < 40% (Phillips 2000; the
 *                 4-week change also predicts healing by 24 weeks, Kantor & Margolis
 *                 2000); other aetiologies: the figures, no flag;
 *   Gilman        (A0 - At) / ((p0 + pt) / 2) / (tt - t0), mm/day, first to last visit;
 *   k             the exponential rate, A(t) = A(t̄) exp(-k (t - t̄)), from a robust fit
 *                 of ln(area) against days (Theil-Sen start, Tukey biweight IRLS), with
 *                 its 95% interval (Student t, n_eff - 2 degrees of freedom), once there
 *                 are 3 visits on 2 or more days;
 *   closure       the day the fitted curve reaches 2% of the first visit's area, with an
 *                 interval from k's and the level's; none when k's interval reaches 0;
 *   volume trend  the same PAR and k for the volume.
 * Each figure carries its uncertainty, propagated from the visits' sd (an unknown sd
 * counts as 1% of the value).
 *
 * Days are any origin (the history uses days since the first visit); visits must be in
 * date order (the store returns them so). Visits with zero area enter the PAR but not
 * the fit. Nothing here allocates or does I/O.
 */
#ifndef WOUNDSCAN_FW_HEALING_H
#define WOUNDSCAN_FW_HEALING_H

#include <stdbool.h>

#define FW_HEAL_CLOSURE_FRACTION 0.02
#define FW_HEAL_MAX_VISITS 1024

typedef struct fw_heal_point {
    double day;                     /* days, non-decreasing */
    double area_mm2, area_sd;       /* sd <= 0 or NaN: unknown */
    double volume_mm3, volume_sd;
    double perimeter_mm, perimeter_sd;
} fw_heal_point;

/* the robust fit of ln(value) against days */
typedef struct fw_heal_fit {
    bool ok;
    double k, k_sd, k_lo, k_hi;     /* per day; the interval is 95% */
    double t_mid, ln_mid, ln_mid_sd;/* the fitted ln(value) at the weighted mean day */
    double dof;                     /* effective points - 2 */
    int used, outliers;             /* points in the fit; of them weighted under 0.5 */
} fw_heal_fit;

typedef struct fw_healing {
    int n;
    double par_percent, par_sd;             /* since the first visit (NaN with n < 2) */
    double par_last_percent, par_last_sd;   /* since the previous visit */
    double par_4wk_percent, par_4wk_sd;     /* NaN when the visits do not bracket day 28 */
    double par_3wk_percent, par_3wk_sd;     /* the same at day 21 */
    int on_track;                           /* 1 yes, 0 no, -1 unknown or no rule */
    const char *flag;                       /* the rule's advice when not on track, else NULL */
    const char *rule;                       /* the rule applied ("Sheehan 2003: ..."), or NULL */
    double gilman_mm_per_day, gilman_sd;    /* NaN with n < 2 or no time between */
    fw_heal_fit area_fit;                   /* k of the area */
    double closure_day, closure_lo, closure_hi; /* NaN when none (closure_hi NaN alone: open) */
    double volume_par_percent, volume_par_sd;
    fw_heal_fit volume_fit;
} fw_healing;

/* Computes every figure for visits v[0..n) of a wound of aetiology (fw_aetiology).
 * Returns 0, or FW_EINVAL when v is NULL with n > 0, n > FW_HEAL_MAX_VISITS, the days are not
 * in order or a value is negative or not finite (out is then all unknown). */
int fw_healing_compute(const fw_heal_point *v, int n, int aetiology, fw_healing *out);

/* The robust fit alone over (t[i], ln y[i]) with sd[i] of y (y > 0; others skipped). */
void fw_heal_fit_log(const double *t, const double *y, const double *sd, int n, fw_heal_fit *out);

/* The value at day d interpolated between the visits around it (both within 14 days
 * of d); returns false when there are none. */
bool fw_heal_interpolate(const double *t, const double *y, const double *sd, int n, double d,
                         double *val, double *val_sd);

/* Two-sided 95% Student t quantile for dof degrees of freedom (>= 1). */
double fw_heal_t95(double dof);

#endif
