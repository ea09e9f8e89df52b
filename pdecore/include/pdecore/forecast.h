/*
 * pdecore/forecast: a wound's margin, area, depth and volume at a future date, from the
 * series of its visits, by a time-dependent PDE fitted to the series (issue 16; the
 * method and its limits in docs/healing.md, "Forecast").
 *
 * The shape. Each visit's margin is a closed curve in its own plane, given as radii
 * r_i(theta_j), j = 0..M-1, theta_j = 2 pi j / M, about a centre the caller chooses (the
 * firmware takes the margin's area centroid). The radii are first smoothed to the
 * Fourier harmonics 0..smooth_harmonics (a traced or scanned margin's pixel zig-zag
 * would otherwise dominate the curvature).
 *
 * The PDE. The margin moves inwards with a normal speed that depends on the direction
 * and on the curvature, and the whole wound contracts towards its centre:
 *
 *     F(theta, t) = w(theta) + beta kappa,   w(theta) = w0 + sum_{h=1..H} (w_hc cos h theta
 *                                                                      + w_hs sin h theta)
 *     dr/dt = - c r - F L / r,               L = sqrt(r^2 + r_theta^2)
 *
 * kappa = (r^2 + 2 r_theta^2 - r r_theta_theta) / L^3 is the polar curve's curvature
 * (1/r for a circle), L / r turns a normal speed into a radial one, c (1/day) is the
 * contraction, beta (mm^2/day) the curve-shortening part (bumps heal faster than
 * bays; it makes the equation parabolic), w (mm/day) the edge's advance round the
 * margin. Discretised on the M angles with central differences (periodic), integrated
 * with Heun's method (RK2) at steps within the explicit scheme's stability limit;
 * no radius falls below 1% of the mean radius the integration started from (healed
 * there).
 *
 * The fit. The P = 3 + 2H parameters p = (c, beta, w0, w_1c, w_1s, ..., w_Hc, w_Hs):
 *  1. collocation: between two consecutive visits (dt > 0) the PDE's right-hand side is
 *     linear in p; at the midpoint shape (r_i + r_{i+1}) / 2 each angle gives one
 *     equation dt * rhs(p) = r_{i+1} - r_i (mm); linear least squares (QR) with a
 *     small ridge on c and beta (2% of their columns' norms) that keeps the system full
 *     rank when the series cannot tell contraction from advance;
 *  2. refinement: Gauss-Newton on the one-visit-ahead residuals (each visit's shape
 *     integrated to the next visit's date, compared with it at every angle), a
 *     numerical Jacobian, the same ridge, each step halved until it lowers the sum of
 *     squares (at most `iterations` steps).
 * beta is kept >= 0 (a negative one would make the equation ill-posed).
 *
 * The band. From the model's one-visit-ahead errors on the series itself, per day of
 * horizon, for the radius (RMS over the angles, mm/day) and for ln(area) (1/day): the
 * larger of (a) the fitted model's in-sample errors times sqrt(pairs / (pairs - 1)) and
 * (b) the out-of-sample errors of the collocation fit of every prefix of at least
 * PDE_FORECAST_MIN_VISITS days forecasting the visit after it. The band grows linearly
 * with the horizon, is +-t of those (ln(area): multiplicative), t the two-sided 95%
 * Student quantile for (pairs + prefixes - 1) degrees of freedom (12.7 with 3 visits,
 * 2.3 with 7 weekly ones), and the area's adds the latest visit's own relative sd in
 * quadrature. The ln(area) rate is at least PDE_FORECAST_LOG_AREA_FLOOR_PER_DAY (2.5%
 * a week), because the one-visit-ahead errors of a few visits that fit each other well
 * understate the model's error: chosen on forecast_eval's healing series (median
 * |error| 2.3% one week ahead), where the band then holds the truth in 97% of 350
 * forecasts (83% without the floor); calibrated on the simulator, not on patients. It is meant as a 95% band and is not
 * one: the model's parameters are constant in time, a healing rate that drifts between
 * visits is outside it, and few visits show little of that (docs/healing.md gives the
 * coverage measured on host-sim's series).
 *
 * Depth and volume. ln(depth) against ln(mean radius) by least squares over the visits
 * (the slope gamma, 1 when the radius hardly changed or fewer than 2 depths are
 * known); the forecast depth is the latest depth times (R / R_latest)^gamma, R the
 * radius of the circle of the margin's planar area. The volume is the latest volume
 * times the forecast's area ratio and depth ratio, with the scatter of ln(V / (A d))
 * over the visits in its band.
 *
 * The area. The measured area (on the skin) at the latest visit times the ratio of the
 * forecast margin's planar area to the latest margin's (both polygons through the
 * radii): the forecast does not need the skin's curvature.
 *
 * Needs at least PDE_FORECAST_MIN_VISITS visits on as many distinct days (else
 * PDE_EEMPTY). Days must be non-decreasing (else PDE_EORDER).
 *
 * Memory: pde_forecast_workspace_size(n, M, params) bytes of the caller's; nothing
 * kept between calls. pde_forecast_fit writes only *fit.
 *
 * Stack bound: 1024 bytes for any function declared here, on Cortex-M0+ and M4F: its
 * worst call chain with a margin (`make size` lists each chain; make test checks the
 * bound, scripts/stack.py).
 */
#ifndef PDECORE_FORECAST_H
#define PDECORE_FORECAST_H

#include "pdecore/pde.h"

#ifdef __cplusplus
extern "C" {
#endif

/* the least ln(area) sd per day of horizon of the band (2.5% a week; see "The band") */
#define PDE_FORECAST_LOG_AREA_FLOOR_PER_DAY (0.025 / 7.0)
#define PDE_FORECAST_MIN_VISITS 3
#define PDE_FORECAST_MAX_VISITS 256
#define PDE_FORECAST_MIN_SAMPLES 16
#define PDE_FORECAST_MAX_SAMPLES 512
#define PDE_FORECAST_MAX_HARMONICS 4
#define PDE_FORECAST_MAX_PARAMS (3 + 2 * PDE_FORECAST_MAX_HARMONICS)

typedef struct pde_forecast_params {
    int harmonics;          /* H of the advance w(theta), 1..4; 0: 3 */
    int smooth_harmonics;   /* the margins' harmonics kept, 2..M/2-1; 0: min(10, M/4) */
    int iterations;         /* Gauss-Newton steps, 0..50; 0: 6; < 0: none (collocation only) */
    pde_real max_step_days; /* the integration's largest step; 0: 0.25 */
} pde_forecast_params;

/* The visits, in date order. Arrays of n; depth, volume, area and area_sd may be NULL
 * (unknown); a value <= 0 or NaN in them is unknown too. */
typedef struct pde_forecast_series {
    int n;                    /* visits, PDE_FORECAST_MIN_VISITS..PDE_FORECAST_MAX_VISITS */
    int samples;              /* M, even, PDE_FORECAST_MIN_SAMPLES..PDE_FORECAST_MAX_SAMPLES */
    const pde_real *day;      /* days (any origin), non-decreasing */
    const pde_real *r;        /* n x M radii, mm, > 0: visit i's at theta_j is r[i M + j] */
    const pde_real *area;     /* the measured area, mm^2 (NULL: the margin's planar area) */
    const pde_real *area_sd;  /* its sd, mm^2 */
    const pde_real *depth;    /* the maximum depth, mm */
    const pde_real *volume;   /* mm^3 */
} pde_forecast_series;

typedef struct pde_forecast_fit {
    int samples, harmonics, smooth_harmonics, n_params;
    int visits, pairs;              /* visits used; intervals with dt > 0 */
    pde_real p[PDE_FORECAST_MAX_PARAMS]; /* c (1/day), beta (mm^2/day), w0, w_1c, w_1s, ... (mm/day) */
    pde_real rms_mm;                /* the one-visit-ahead radius error in the series, RMS, mm */
    pde_real radius_rate_sd;        /* the band's radius sd per day of horizon, mm/day */
    pde_real log_area_rate_sd;      /* the band's ln(area) sd per day of horizon, 1/day */
    int band_dof;                   /* the errors behind them, less one: the band's Student t */
    pde_real collocation_rms_mm;    /* the same RMS after step 1 alone (how much 2 helped) */
    int iterations;                 /* Gauss-Newton steps taken */
    pde_real max_step_days;
    pde_real depth_gamma;           /* depth ~ R^gamma */
    pde_real depth_log_sd;          /* residual sd of ln(depth) in that fit */
    pde_real shape_log_sd;          /* sd of ln(V / (A d)) over the visits */
} pde_forecast_fit;

/* One forecast. r, r_lo, r_hi: the caller's arrays of M (r_lo, r_hi may be NULL). Values
 * that cannot be forecast (no depth, no volume in the series) are NaN. */
typedef struct pde_forecast_out {
    pde_real *r, *r_lo, *r_hi;      /* the margin and its band, radii about the latest
                                       visit's centre, mm */
    pde_real day, horizon_days;     /* the date asked for, and days after the latest visit */
    pde_real planar_area_mm2;       /* the forecast polygon's own area */
    pde_real area_mm2, area_lo, area_hi;       /* the measured-area scale, with its band */
    pde_real depth_mm, depth_lo, depth_hi;
    pde_real volume_mm3, volume_lo, volume_hi;
} pde_forecast_out;

/* Workspace bytes for pde_forecast_fit and pde_forecast_predict over n visits of M
 * samples; 0 when the sizes or params are out of range. */
size_t pde_forecast_workspace_size(int n, int samples, const pde_forecast_params *params);

/* Fits the model to the series (params NULL: defaults). Returns 0, or PDE_EINVAL (sizes,
 * NULL arrays, params out of range), PDE_EDOM (a non-finite day or radius, or a radius
 * <= 0), PDE_EORDER (days decreasing), PDE_EEMPTY (fewer than PDE_FORECAST_MIN_VISITS
 * distinct days), PDE_ENOSPC, PDE_ESINGULAR, PDE_ECONV (the integration blew up). */
int pde_forecast_fit_series(const pde_forecast_series *s, const pde_forecast_params *params,
                            void *work, size_t work_bytes, pde_forecast_fit *fit);

/* The forecast at `day` (>= the latest visit's; the same day gives the latest visit's
 * smoothed shape) from a fit of the same series. Returns 0, or PDE_EINVAL (a fit of
 * another size, day before the latest visit or more than 3650 days after it),
 * PDE_EDOM, PDE_ENOSPC, PDE_ECONV. */
int pde_forecast_predict(const pde_forecast_series *s, const pde_forecast_fit *fit, pde_real day,
                         void *work, size_t work_bytes, pde_forecast_out *out);

/* Integrates the PDE with parameters p (c, beta, w0, w_1c, w_1s, .. for `harmonics` H,
 * 1..4) from radii r0 over dt >= 0 days into r1 (M = samples each, r1 may be r0), steps at
 * most max_step_days (0: 0.25); work: pde_forecast_workspace_size(1, M, params with that
 * H) bytes. Returns 0, PDE_EINVAL (sizes, a radius <= 0, a non-finite input), PDE_ENOSPC,
 * PDE_ECONV. For tests and for making series with known parameters. */
int pde_forecast_evolve(const pde_real *r0, int samples, int harmonics, const pde_real *p,
                        pde_real dt, pde_real max_step_days, pde_real *r1, void *work,
                        size_t work_bytes);

/* The area of the polygon through the radii at theta_j, mm^2. */
pde_real pde_forecast_polar_area(const pde_real *r, int samples);

/* The radii at theta_j = 2 pi j / M (M = samples, 3..65536) about (cx, cy) of the closed
 * polygon xy (n vertices, x y pairs): on each ray the farthest crossing. Returns 0, PDE_EINVAL, PDE_EDOM, or
 * PDE_EDEGEN (a ray without a crossing: the centre is outside). */
int pde_forecast_polar_from_polygon(const pde_real *xy, int n, pde_real cx, pde_real cy,
                                    int samples, pde_real *r);

/* The polygon's area centroid (and its signed area, mm^2, counter-clockwise positive).
 * Returns 0, PDE_EINVAL, PDE_EDEGEN (zero area). */
int pde_forecast_polygon_centroid(const pde_real *xy, int n, pde_real *cx, pde_real *cy,
                                  pde_real *area);

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_FORECAST_H */
