/*
 * woundscan history: a patient's wounds, their visits and the healing trend, as text,
 * JSON (docs/measurements.md) or a picture (fw/chart.h); with --forecast DATE the shape
 * forecast at that date too (fw/forecast.h).
 */
#include "fw/chart.h"
#include "fw/cmd.h"
#include "fw/history.h"
#include "fw/store.h"

#include <cjson/cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* the latest visit's capture measured again for the picture's overlay (NULL when it was
 * not kept or no longer measures) */
static fw_cmd_shot *latest_shot(const fw_history *h, fw_cmd_shot *shot, char *note, size_t len)
{
    const fw_visit *v = h->n > 0 ? &h->visits[h->n - 1] : NULL;
    struct stat st;
    if (v == NULL || v->capture_path[0] == '\0' || stat(v->capture_path, &st) != 0) {
        snprintf(note, len, "no capture kept for the latest visit");
        return NULL;
    }
    fw_measure_opts mo = fw_measure_defaults();
    mo.auto_margin = v->auto_margin;
    char err[512] = "";
    if (fw_cmd_measure(v->capture_path, &mo, shot, err, sizeof err) != 0) {
        fw_cmd_shot_free(shot);
        snprintf(note, len, "the latest capture does not measure again: %.200s", err);
        return NULL;
    }
    return shot;
}

int fw_cmd_history(int argc, char **argv)
{
    const char *db = NULL, *patient = NULL, *wound = NULL, *png = NULL, *fdate = NULL;
    static const char *const names[] = {"--db", "--patient", "--wound", "--png", "--forecast", "--json"};
    const char **slots[] = {&db, &patient, &wound, &png, &fdate, NULL};
    bool flags[6] = {false, false, false, false, false, false};
    int u = fw_cmd_options(argc, argv, names, slots, flags, 6);
    if (u != 0) {
        return u < 0 ? 0 : u;
    }
    bool json = flags[5];
    if (db == NULL || patient == NULL) {
        return fw_cmd_usage_error("history", "give --db and --patient", NULL);
    }
    int64_t forecast_day = 0;
    if (fdate != NULL && (fw_date_parse(fdate, &forecast_day) != 0 || strlen(fdate) != 10)) {
        return fw_cmd_usage_error("history", "--forecast takes a date YYYY-MM-DD, not", fdate);
    }
    char err[512];
    struct stat st;
    if (stat(db, &st) != 0) {
        return fw_cmd_fail(db, "no such record store");
    }
    fw_store *s = NULL;
    /* a damaged row is skipped with a warning; the rest is shown */
    fw_store_opts so = {.damaged = fw_cmd_store_damaged};
    if (fw_store_open(db, &so, &s, err, sizeof err) != 0) {
        return fw_cmd_fail(db, err);
    }
    fw_history *h = NULL;
    int n = 0;
    int r = fw_cmd_load_histories(s, patient, wound, &h, &n, err, sizeof err);
    fw_store_close(s);
    if (r != 0) {
        return fw_cmd_fail(db, err);
    }
    int rc = 0;
    /* the forecast of every wound shown; one that cannot be forecast refuses the command */
    for (int i = 0; fdate != NULL && i < n && rc == 0; i++) {
        if (fw_history_forecast(&h[i], forecast_day, err, sizeof err) != 0) {
            rc = fw_cmd_fail("--forecast", err);
        }
    }
    if (rc != 0) {
        for (int i = 0; i < n; i++) {
            fw_history_free(&h[i]);
        }
        free(h);
        return rc;
    }
    if (json) {
        cJSON *j = fw_history_json(patient, h, n);
        char *text = cJSON_Print(j);
        cJSON_Delete(j);
        rc = text != NULL && puts(text) >= 0 ? 0 : fw_cmd_fail(db, "could not write the JSON");
        free(text);
    } else {
        printf("WoundScan history  patient %s  (%d wound%s)\n", patient, n, n == 1 ? "" : "s");
        for (int i = 0; i < n; i++) {
            fw_history_write_text(&h[i], stdout);
        }
    }
    if (rc == 0 && png != NULL) {
        if (n == 0 || h[0].n == 0) {
            rc = fw_cmd_fail(png, "no visits to draw");
        } else {
            fw_cmd_shot shot, *sp;
            char note[256] = "";
            sp = latest_shot(&h[0], &shot, note, sizeof note);
            if (fw_chart_history_png(png, &h[0], sp != NULL ? &sp->scan : NULL,
                                     sp != NULL ? &sp->m : NULL, note, err, sizeof err) != 0) {
                rc = fw_cmd_fail(png, err);
            }
            if (sp != NULL) {
                fw_cmd_shot_free(sp);
            }
        }
    }
    for (int i = 0; i < n; i++) {
        fw_history_free(&h[i]);
    }
    free(h);
    return rc;
}
