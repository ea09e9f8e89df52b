/*
 * One wound's history: figures, JSON and text (fw/history.h).
 */
#include "fw/history.h"
#include "fw/status.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int64_t fw_history_visit_day(const fw_visit *v)
{
    int64_t d = 0;
    return fw_date_parse(v->taken_at, &d) == 0 ? d : 0;
}

void fw_history_date(const fw_history *h, double day, char buf[11])
{
    fw_date_format(h->first_day + (int64_t)floor(day + 0.5), buf);
}

int fw_history_load(fw_store *s, const fw_wound *w, fw_history *h, char *err, size_t errlen)
{
    memset(h, 0, sizeof *h);
    h->wound = *w;
    int r = fw_store_visits(s, w->patient, w->wound, &h->visits, &h->n, err, errlen);
    if (r != 0) {
        return r;
    }
    if (h->n > FW_HEAL_MAX_VISITS) {
        h->n = FW_HEAL_MAX_VISITS; /* the oldest FW_HEAL_MAX_VISITS: more is not a wound's */
    }
    h->points = calloc((size_t)(h->n > 0 ? h->n : 1), sizeof *h->points);
    if (h->points == NULL) {
        fw_history_free(h);
        snprintf(err, errlen, "out of memory");
        return FW_STORE_ENOMEM;
    }
    h->first_day = h->n > 0 ? fw_history_visit_day(&h->visits[0]) : 0;
    for (int i = 0; i < h->n; i++) {
        const fw_visit *v = &h->visits[i];
        h->points[i] = (fw_heal_point){(double)(fw_history_visit_day(v) - h->first_day),
                                       v->area_mm2, v->area_sd, v->volume_mm3, v->volume_sd,
                                       v->perimeter_mm, v->perimeter_sd};
    }
    if (fw_healing_compute(h->points, h->n, w->aetiology, &h->heal) != 0) {
        fw_history_free(h);
        snprintf(err, errlen, "wound '%s': the stored visits cannot be trended", w->wound);
        return FW_STORE_ECORRUPT;
    }
    return 0;
}

int fw_history_forecast(fw_history *h, int64_t date, char *err, size_t errlen)
{
    fw_forecast *f = malloc(sizeof *f);
    if (f == NULL) {
        return fw_fail(err, errlen, FW_ENOMEM, "out of memory");
    }
    int rc = fw_forecast_compute(h, date, f, err, errlen);
    if (rc != 0) {
        free(f);
        return rc;
    }
    free(h->forecast);
    h->forecast = f;
    return 0;
}

void fw_history_free(fw_history *h)
{
    free(h->visits);
    free(h->points);
    free(h->forecast);
    h->visits = NULL;
    h->points = NULL;
    h->forecast = NULL;
    h->n = 0;
}

static void num(cJSON *o, const char *k, double v)
{
    if (isfinite(v)) {
        cJSON_AddNumberToObject(o, k, v);
    } else {
        cJSON_AddNullToObject(o, k);
    }
}

static void pair(cJSON *o, const char *k, bool ok, double lo, double hi)
{
    if (ok && isfinite(lo) && isfinite(hi)) {
        double p[2] = {lo, hi};
        cJSON_AddItemToObject(o, k, cJSON_CreateDoubleArray(p, 2));
    } else {
        cJSON_AddNullToObject(o, k);
    }
}

cJSON *fw_history_wound_json(const fw_history *h)
{
    const fw_healing *g = &h->heal;
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "wound", h->wound.wound);
    cJSON_AddStringToObject(o, "aetiology", fw_aetiology_name(h->wound.aetiology));
    cJSON_AddStringToObject(o, "site", h->wound.site);
    cJSON *va = cJSON_AddArrayToObject(o, "visits");
    for (int i = 0; i < h->n; i++) {
        const fw_visit *v = &h->visits[i];
        cJSON *e = cJSON_CreateObject();
        char date[11];
        fw_date_format(fw_history_visit_day(v), date);
        cJSON_AddStringToObject(e, "date", date);
        cJSON_AddNumberToObject(e, "day", h->points[i].day);
        num(e, "area_mm2", v->area_mm2);
        num(e, "volume_mm3", v->volume_mm3);
        num(e, "max_depth_mm", v->max_depth_mm);
        num(e, "perimeter_mm", v->perimeter_mm);
        num(e, "length_mm", v->length_mm);
        num(e, "width_mm", v->width_mm);
        num(e, "area_sd_mm2", v->area_sd);
        num(e, "volume_sd_mm3", v->volume_sd);
        cJSON_AddStringToObject(e, "margin", v->from_template ? "manual" : v->auto_margin ? "auto" : "outline");
        cJSON_AddStringToObject(e, "source", v->from_template ? "template" : "scan");
        cJSON_AddItemToArray(va, e);
    }
    num(o, "par_percent", g->par_percent);
    num(o, "par_sd_percent", g->par_sd);
    num(o, "par_last_percent", g->par_last_percent);
    num(o, "par_last_sd_percent", g->par_last_sd);
    num(o, "par_4wk_percent", g->par_4wk_percent);
    num(o, "par_4wk_sd_percent", g->par_4wk_sd);
    num(o, "par_3wk_percent", g->par_3wk_percent);
    if (g->on_track < 0) {
        cJSON_AddNullToObject(o, "on_track");
    } else {
        cJSON_AddBoolToObject(o, "on_track", g->on_track == 1);
    }
    if (g->flag != NULL) {
        cJSON_AddStringToObject(o, "flag", g->flag);
    } else {
        cJSON_AddNullToObject(o, "flag");
    }
    num(o, "gilman_mm_per_day", g->gilman_mm_per_day);
    num(o, "gilman_sd_mm_per_day", g->gilman_sd);
    const fw_heal_fit *f = &g->area_fit;
    num(o, "k_per_day", f->ok ? f->k : NAN);
    num(o, "k_sd_per_day", f->ok ? f->k_sd : NAN);
    pair(o, "k_ci", f->ok, f->k_lo, f->k_hi);
    if (isfinite(g->closure_day)) {
        char d[11];
        fw_history_date(h, g->closure_day, d);
        cJSON_AddStringToObject(o, "predicted_closure", d);
        cJSON *ci = cJSON_AddArrayToObject(o, "predicted_closure_ci");
        fw_history_date(h, g->closure_lo, d);
        cJSON_AddItemToArray(ci, cJSON_CreateString(d));
        if (isfinite(g->closure_hi)) {
            fw_history_date(h, g->closure_hi, d);
            cJSON_AddItemToArray(ci, cJSON_CreateString(d));
        } else {
            cJSON_AddItemToArray(ci, cJSON_CreateNull());
        }
    } else {
        cJSON_AddNullToObject(o, "predicted_closure");
        cJSON_AddNullToObject(o, "predicted_closure_ci");
    }
    cJSON *vt = cJSON_AddObjectToObject(o, "volume_trend");
    num(vt, "pvr_percent", g->volume_par_percent);
    num(vt, "pvr_sd_percent", g->volume_par_sd);
    const fw_heal_fit *fv = &g->volume_fit;
    num(vt, "k_per_day", fv->ok ? fv->k : NAN);
    pair(vt, "k_ci", fv->ok, fv->k_lo, fv->k_hi);
    if (h->forecast != NULL) {
        cJSON_AddItemToObject(o, "forecast", fw_forecast_json(h, h->forecast));
    }
    return o;
}

cJSON *fw_history_json(const char *patient, const fw_history *h, int n)
{
    cJSON *root = cJSON_CreateObject();
    cJSON_AddStringToObject(root, "format", "woundscan-history");
    cJSON_AddNumberToObject(root, "version", 1);
    cJSON_AddStringToObject(root, "patient", patient);
    cJSON *wa = cJSON_AddArrayToObject(root, "wounds");
    for (int i = 0; i < n; i++) {
        cJSON_AddItemToArray(wa, fw_history_wound_json(&h[i]));
    }
    return root;
}

/* "12.3% ± 0.4" or "—" */
static const char *pct(char *buf, size_t n, double v, double sd)
{
    if (!isfinite(v)) {
        return "—";
    }
    if (isfinite(sd)) {
        snprintf(buf, n, "%.1f%% ± %.1f", v, sd);
    } else {
        snprintf(buf, n, "%.1f%%", v);
    }
    return buf;
}

int fw_history_write_text(const fw_history *h, FILE *out)
{
    const fw_healing *g = &h->heal;
    char a[64], b[64];
    fprintf(out, "wound %s  %s%s%s%s%s\n", h->wound.wound, fw_aetiology_name(h->wound.aetiology),
            h->wound.site[0] ? "  " : "", h->wound.site, h->wound.first_seen[0] ? "  first seen " : "",
            h->wound.first_seen);
    fprintf(out, "  date         day   area cm²        volume mL       max depth cm  perimeter cm  margin\n");
    for (int i = 0; i < h->n; i++) {
        const fw_visit *v = &h->visits[i];
        char d[11];
        fw_date_format(fw_history_visit_day(v), d);
        fprintf(out, "  %s  %4.0f  %6.2f ± %-5.2f  %6.2f ± %-5.3f  %6.2f        %6.2f        %s\n", d,
                h->points[i].day, v->area_mm2 / 100, isfinite(v->area_sd) ? v->area_sd / 100 : 0,
                v->volume_mm3 / 1000, isfinite(v->volume_sd) ? v->volume_sd / 1000 : 0,
                v->max_depth_mm / 10, v->perimeter_mm / 10,
                v->from_template ? "manual (template)" : v->auto_margin ? "auto" : "outline");
    }
    if (h->n < 2) {
        fprintf(out, "  one visit: the trend starts at the next\n");
        return ferror(out) ? -1 : 0;
    }
    fprintf(out, "  area reduction   %s since the first visit, %s since the last\n",
            pct(a, sizeof a, g->par_percent, g->par_sd), pct(b, sizeof b, g->par_last_percent, g->par_last_sd));
    fprintf(out, "  at 4 weeks       %s", pct(a, sizeof a, g->par_4wk_percent, g->par_4wk_sd));
    fprintf(out, "   (3 weeks: %s)\n", pct(b, sizeof b, g->par_3wk_percent, g->par_3wk_sd));
    if (g->on_track >= 0) {
        fprintf(out, "  on track         %s  [%s]\n", g->on_track ? "yes" : "NO", g->rule);
    }
    if (g->flag != NULL) {
        fprintf(out, "  REVIEW           %s\n", g->flag);
    }
    if (isfinite(g->gilman_mm_per_day)) {
        fprintf(out, "  margin advance   %.3f ± %.3f mm/day (Gilman)\n", g->gilman_mm_per_day, g->gilman_sd);
    }
    const fw_heal_fit *f = &g->area_fit;
    if (f->ok) {
        fprintf(out, "  healing rate k   %.4f /day (95%%: %.4f to %.4f)%s\n", f->k, f->k_lo, f->k_hi,
                f->outliers ? "; a visit down-weighted as an outlier" : "");
    } else {
        fprintf(out, "  healing rate k   — (needs 3 visits)\n");
    }
    if (isfinite(g->closure_day)) {
        char c0[11], c1[11], c2[11];
        fw_history_date(h, g->closure_day, c0);
        fw_history_date(h, g->closure_lo, c1);
        if (isfinite(g->closure_hi)) {
            fw_history_date(h, g->closure_hi, c2);
        } else {
            snprintf(c2, sizeof c2, "open");
        }
        fprintf(out, "  closure expected %s (95%%: %s to %s)\n", c0, c1, c2);
    } else if (f->ok) {
        fprintf(out, "  closure expected — (the area is not falling)\n");
    }
    fprintf(out, "  volume           %s since the first visit",
            pct(a, sizeof a, g->volume_par_percent, g->volume_par_sd));
    if (g->volume_fit.ok) {
        fprintf(out, ", k %.4f /day (95%%: %.4f to %.4f)", g->volume_fit.k, g->volume_fit.k_lo,
                g->volume_fit.k_hi);
    }
    fputc('\n', out);
    if (h->forecast != NULL && fw_forecast_write_text(h, h->forecast, out) != 0) {
        return -1;
    }
    return ferror(out) ? -1 : 0;
}

int fw_history_write_trend(const fw_history *h, FILE *out)
{
    const fw_healing *g = &h->heal;
    if (h->n < 2) {
        fprintf(out, "  trend         first visit of wound %s: the trend starts at the next\n", h->wound.wound);
        return ferror(out) ? -1 : 0;
    }
    char a[64], b[64], d[11];
    fw_date_format(fw_history_visit_day(&h->visits[h->n - 2]), d);
    fprintf(out, "  trend         area %s since %s, %s since the first visit (%d visits)\n",
            pct(a, sizeof a, g->par_last_percent, g->par_last_sd), d,
            pct(b, sizeof b, g->par_percent, g->par_sd), h->n);
    if (g->area_fit.ok) {
        fprintf(out, "                healing rate k %.4f /day (95%%: %.4f to %.4f)\n", g->area_fit.k,
                g->area_fit.k_lo, g->area_fit.k_hi);
    }
    if (g->flag != NULL) {
        fprintf(out, "  REVIEW        %s\n", g->flag);
    }
    return ferror(out) ? -1 : 0;
}
