/*
 * woundscan export: a patient's record as a FHIR R4 Bundle (fw/fhir.h).
 */
#include "fw/cmd.h"
#include "fw/fhir.h"
#include "fw/history.h"
#include "fw/store.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

int fw_cmd_load_histories(fw_store *s, const char *patient, const char *only, fw_history **out,
                          int *n, char *err, size_t errlen)
{
    *out = NULL;
    *n = 0;
    fw_wound *wl = NULL;
    int nw = 0;
    int r = fw_store_wounds(s, patient, &wl, &nw, err, errlen);
    if (r != 0) {
        return r;
    }
    fw_history *h = calloc((size_t)(nw > 0 ? nw : 1), sizeof *h);
    if (h == NULL) {
        free(wl);
        snprintf(err, errlen, "out of memory");
        return FW_STORE_ENOMEM;
    }
    int k = 0;
    for (int i = 0; i < nw && r == 0; i++) {
        if (only != NULL && strcmp(wl[i].wound, only) != 0) {
            continue;
        }
        r = fw_history_load(s, &wl[i], &h[k], err, errlen);
        k += r == 0;
    }
    free(wl);
    if (r == 0 && only != NULL && k == 0) {
        snprintf(err, errlen, "patient '%s' has no wound '%s'", patient, only);
        r = FW_STORE_ENOENT;
    }
    if (r != 0) {
        for (int i = 0; i < k; i++) {
            fw_history_free(&h[i]);
        }
        free(h);
        return r;
    }
    *out = h;
    *n = k;
    return 0;
}

int fw_cmd_export(int argc, char **argv)
{
    const char *db = NULL, *patient = NULL, *fhir = NULL;
    static const char *const names[] = {"--db", "--patient", "--fhir"};
    const char **slots[] = {&db, &patient, &fhir};
    int u = fw_cmd_options(argc, argv, names, slots, NULL, 3);
    if (u != 0) {
        return u < 0 ? 0 : u;
    }
    if (db == NULL || patient == NULL || fhir == NULL) {
        return fw_cmd_usage_error("export", "give --db, --patient and --fhir OUT.json", NULL);
    }
    char err[512];
    fw_store *s = NULL;
    /* a damaged row is skipped with a warning; the rest is shown */
    fw_store_opts so = {.damaged = fw_cmd_store_damaged};
    if (fw_store_open(db, &so, &s, err, sizeof err) != 0) {
        return fw_cmd_fail(db, err);
    }
    fw_history *h = NULL;
    int n = 0;
    int r = fw_cmd_load_histories(s, patient, NULL, &h, &n, err, sizeof err);
    fw_store_close(s);
    if (r != 0) {
        return fw_cmd_fail(db, err);
    }
    char stamp[32];
    time_t now = time(NULL);
    struct tm tm;
    gmtime_r(&now, &tm);
    strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%SZ", &tm);
    cJSON *b = fw_fhir_bundle(patient, h, n, stamp);
    for (int i = 0; i < n; i++) {
        fw_history_free(&h[i]);
    }
    free(h);
    char *text = b != NULL ? cJSON_Print(b) : NULL;
    cJSON_Delete(b);
    if (text == NULL) {
        return fw_cmd_fail(fhir, "out of memory");
    }
    FILE *f = fopen(fhir, "w");
    if (f == NULL) {
        int e = errno;
        free(text);
        return fw_cmd_fail(fhir, strerror(e));
    }
    bool ok = fputs(text, f) >= 0 && fputc('\n', f) != EOF;
    ok = fclose(f) == 0 && ok;
    free(text);
    if (!ok) {
        return fw_cmd_fail(fhir, "could not be written");
    }
    return 0;
}
