/*
 * A wound's history: its visits from the store turned into the healing figures
 * (fw/healing.h) and written as the `woundscan history` JSON object and text
 * (docs/measurements.md, "The history as JSON"). The FHIR export and the pictures read
 * the same figures, so every output of one wound agrees.
 */
#ifndef WOUNDSCAN_FW_HISTORY_H
#define WOUNDSCAN_FW_HISTORY_H

#include <cjson/cJSON.h>
#include <stdio.h>

#include "fw/forecast.h"
#include "fw/healing.h"
#include "fw/store.h"

typedef struct fw_history {
    fw_wound wound;
    fw_visit *visits;         /* sorted by date; owned (fw_history_free) */
    int n;
    int64_t first_day;        /* the first visit's date, days since 1970-01-01 */
    fw_heal_point *points;    /* per visit; day = days since the first visit */
    fw_healing heal;
    fw_forecast *forecast;    /* the shape forecast when asked for (fw_history_forecast), else NULL; owned */
} fw_history;

/* Loads one wound's visits and computes its figures. Returns 0 or a FW_STORE_E* code
 * with a reason in err. */
int fw_history_load(fw_store *s, const fw_wound *w, fw_history *h, char *err, size_t errlen);
void fw_history_free(fw_history *h);

/* Adds the shape forecast at date (days since 1970-01-01) to h (fw/forecast.h): its JSON
 * gains "forecast", its text the forecast's lines, its picture the forecast. Returns 0 or
 * fw_forecast_compute's code with err. */
int fw_history_forecast(fw_history *h, int64_t date, char *err, size_t errlen);

/* A visit's date (the first 10 bytes of taken_at) as days since 1970-01-01. */
int64_t fw_history_visit_day(const fw_visit *v);

/* The wound's object of the history JSON (a new cJSON; the caller deletes it). */
cJSON *fw_history_wound_json(const fw_history *h);

/* The whole `woundscan history --json` object for a patient's wounds. */
cJSON *fw_history_json(const char *patient, const fw_history *h, int n);

/* The clinician's text for one wound. Returns 0 or -1. */
int fw_history_write_text(const fw_history *h, FILE *out);

/* The trend since the previous visit, as text lines (after a `woundscan visit`). */
int fw_history_write_trend(const fw_history *h, FILE *out);

/* Day offset (days since the first visit, may be fractional) as YYYY-MM-DD. */
void fw_history_date(const fw_history *h, double day, char buf[11]);

#endif
