/*
 * The shape forecast of a wound's history (`woundscan history --forecast DATE`; the
 * method and its limits in docs/healing.md, "Forecast"): the visits' stored margins
 * (the bed patch's margin curve of each visit's pde_record), their areas, depths and
 * volumes go to pdecore/forecast, whose curvature-dependent margin advance is fitted to
 * them and integrated to the date.
 *
 * Each margin is taken in its own plane (the least-squares plane of the curve, normal
 * towards the camera; in-plane axes from the camera's x axis), about its own area
 * centroid: the device is not at the same place at every visit, so positions are not
 * compared between visits, only shapes. The camera's roll about the wound is assumed
 * the same at every visit (nothing in a visit fixes it).
 *
 * Visits whose record holds no model (or does not decode), and manual visits (a
 * template's margin, record flag from_template, is no observation of the wound's shape),
 * are left out of the forecast (they stay in the area trend). Needs FW_FORECAST_MIN_VISITS visits with a margin, on
 * as many different days.
 */
#ifndef WOUNDSCAN_FW_FORECAST_H
#define WOUNDSCAN_FW_FORECAST_H

#include <cjson/cJSON.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "pdecore/forecast.h"

#define FW_FORECAST_MIN_VISITS PDE_FORECAST_MIN_VISITS
#define FW_FORECAST_SAMPLES 64
#define FW_FORECAST_MAX_DAYS 365  /* the furthest date after the latest visit */

/* why a visit is left out of the forecast (fw_forecast.left_out; the JSON's
 * "visits_left_out", each with its "taken_at" and "reason": "manual", "no record",
 * "no margin") */
#define FW_FORECAST_MANUAL 1      /* a manual visit: a template's margin, no observation */
#define FW_FORECAST_NO_RECORD 2   /* stored without its record */
#define FW_FORECAST_NO_MARGIN 3   /* its record holds no usable margin (no model, or it does
                                     not decode, or the margin is seen edge-on) */

struct fw_history;

typedef struct fw_forecast {
    int64_t date;                 /* days since 1970-01-01 */
    double day;                   /* days since the wound's first visit */
    double horizon_days;          /* after the latest visit */
    int visits_used;
    struct {
        int visit;                /* index into the history's visits */
        int why;                  /* FW_FORECAST_MANUAL, _NO_RECORD, _NO_MARGIN */
    } left_out[PDE_FORECAST_MAX_VISITS];
    int n_left_out;               /* of the visits considered, those left out */
    double area_mm2, area_lo, area_hi;        /* 95% band (docs/healing.md) */
    double volume_mm3, volume_lo, volume_hi;  /* NaN when the visits carry none */
    double depth_mm, depth_lo, depth_hi;      /* the maximum depth */
    double exp_area_mm2;          /* the exponential fit of the areas alone at the date, NaN without one */
    double r[FW_FORECAST_SAMPLES], r_lo[FW_FORECAST_SAMPLES], r_hi[FW_FORECAST_SAMPLES];
    /* the latest margin's frame (camera mm): theta_j = 2 pi j / SAMPLES from e1 towards e2
     * about centre; the forecast margin is centre + r_j (cos theta_j e1 + sin theta_j e2) */
    double centre[3], e1[3], e2[3];
    pde_forecast_fit fit;
} fw_forecast;

/* Forecasts wound h at date (days since 1970-01-01). Returns 0, or with a one-line reason
 * in err: FW_ENOFORECAST (too few visits with a margin, naming how many are needed; the
 * fit's refusal, with pdecore's reason), FW_EUSAGE (a date before the latest visit or
 * more than FW_FORECAST_MAX_DAYS after it), FW_ENOMEM. */
int fw_forecast_compute(const struct fw_history *h, int64_t date, fw_forecast *out, char *err,
                        size_t errlen);

/* The word for a left_out reason ("manual", "no record", "no margin"). */
const char *fw_forecast_left_out_reason(int why);

/* The forecast as the history JSON's "forecast" object (docs/measurements.md). */
cJSON *fw_forecast_json(const struct fw_history *h, const fw_forecast *f);

/* The clinician's lines. Returns 0 or -1. */
int fw_forecast_write_text(const struct fw_history *h, const fw_forecast *f, FILE *out);

/* The forecast margin's vertex j in camera coordinates (mm), from r (f->r, r_lo or r_hi). */
void fw_forecast_point(const fw_forecast *f, const double *r, int j, double xyz[3]);

#endif
