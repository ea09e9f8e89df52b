/*
 * woundscan visit: measure a capture, store it as a visit of a patient's wound (the
 * patient and the wound are created on first use) and print the report with the trend
 * since the last visit. With --manual L,W,D instead of a capture, the visit is a PDE
 * template from hand measurements (fw/template.h), stored as source 'template' with its
 * version-2 record, so the trend mixes scanned and manual visits.
 */
#include "fw/clock.h"
#include "fw/cmd.h"
#include "fw/outline.h"
#include "fw/history.h"
#include "fw/report.h"
#include "fw/store.h"
#include "fw/template.h"

#include <cjson/cJSON.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

typedef struct visit_args {
    const char *capture, *db, *patient, *wound, *date, *site, *snomed, *outline, *note;
    const char *manual;          /* --manual L,W,D: a template visit */
    pde_template_input tmpl;     /* its measurements and class */
    bool tmpl_options;           /* a template option was given */
    int aetiology;
    bool auto_margin, json, timing;
} visit_args;

static int parse(int argc, char **argv, visit_args *a)
{
    memset(a, 0, sizeof *a);
    a->aetiology = -1;
    fw_template_defaults(&a->tmpl);
    for (int i = 2; i < argc; i++) {
        const char *o = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        const char **slot = NULL;
        if (strcmp(o, "--length") != 0 && strcmp(o, "--width") != 0 && strcmp(o, "--depth") != 0) {
            int k = fw_template_option("visit", argc, argv, &i, &a->tmpl);
            if (k == 2) {
                return 2;
            }
            if (k == 1) {
                a->tmpl_options = true;
                continue;
            }
        }
        if (strcmp(o, "--json") == 0) {
            a->json = true;
            continue;
        }
        if (strcmp(o, "--auto-margin") == 0) {
            a->auto_margin = true;
            continue;
        }
        if (strcmp(o, "--time") == 0) {
            a->timing = true;
            continue;
        }
        if (strcmp(o, "--db") == 0) {
            slot = &a->db;
        } else if (strcmp(o, "--patient") == 0) {
            slot = &a->patient;
        } else if (strcmp(o, "--wound") == 0) {
            slot = &a->wound;
        } else if (strcmp(o, "--date") == 0) {
            slot = &a->date;
        } else if (strcmp(o, "--site") == 0) {
            slot = &a->site;
        } else if (strcmp(o, "--snomed") == 0) {
            slot = &a->snomed;
        } else if (strcmp(o, "--outline") == 0) {
            slot = &a->outline;
        } else if (strcmp(o, "--note") == 0) {
            slot = &a->note;
        } else if (strcmp(o, "--manual") == 0) {
            slot = &a->manual;
        } else if (strcmp(o, "--aetiology") == 0 && v != NULL) {
            a->aetiology = fw_aetiology_parse(v);
            if (a->aetiology < 0) {
                return fw_cmd_usage_error("visit", "--aetiology: one of venous, diabetic-foot, pressure, "
                                          "arterial, surgical, other, not", v);
            }
            i++;
            continue;
        } else if (o[0] == '-' || a->capture != NULL) {
            return fw_cmd_usage_error("visit", "unexpected argument", o);
        } else {
            a->capture = o;
            continue;
        }
        if (v == NULL) {
            return fw_cmd_usage_error("visit", "missing value of", o);
        }
        *slot = v;
        i++;
    }
    if (a->manual != NULL && (a->capture != NULL || a->outline != NULL || a->auto_margin)) {
        return fw_cmd_usage_error("visit", "--manual takes no capture, --outline or --auto-margin", NULL);
    }
    if (a->manual == NULL && a->tmpl_options) {
        return fw_cmd_usage_error("visit", "--class, --roughness, --limb-radius and --ruler-sd go with --manual",
                                  NULL);
    }
    if ((a->capture == NULL && a->manual == NULL) || a->db == NULL || a->patient == NULL ||
        a->wound == NULL) {
        return fw_cmd_usage_error("visit", "name a capture (or --manual L,W,D), --db, --patient and --wound",
                                  NULL);
    }
    if (a->manual != NULL && fw_template_parse_lwd("visit", a->manual, &a->tmpl) != 0) {
        return 2;
    }
    int64_t d;
    if (a->date != NULL && (strlen(a->date) != 10 || fw_date_parse(a->date, &d) != 0)) {
        return fw_cmd_usage_error("visit", "--date: expected a real date YYYY-MM-DD, not", a->date);
    }
    if ((a->site != NULL && strlen(a->site) >= FW_STORE_TEXT_MAX) ||
        (a->snomed != NULL && strlen(a->snomed) >= FW_STORE_TEXT_MAX) ||
        (a->note != NULL && strlen(a->note) >= FW_STORE_NOTE_MAX)) {
        return fw_cmd_usage_error("visit", "--site, --snomed or --note: too long", NULL);
    }
    return 0;
}

/* the visit's time: --date, else the capture's own time, else now */
static void taken_at(const visit_args *a, const char *captured_at, char *buf, size_t len)
{
    int64_t d;
    if (a->date != NULL) {
        snprintf(buf, len, "%s", a->date);
    } else if (fw_date_parse(captured_at, &d) == 0 && strlen(captured_at) < len) {
        snprintf(buf, len, "%s", captured_at);
    } else {
        time_t now = time(NULL);
        struct tm tm;
        gmtime_r(&now, &tm);
        strftime(buf, len, "%Y-%m-%dT%H:%M:%SZ", &tm);
    }
}

static void fill_visit(const visit_args *a, const fw_cmd_shot *shot, fw_visit *v)
{
    const fw_report *r = &shot->m.report;
    memset(v, 0, sizeof *v);
    snprintf(v->patient, sizeof v->patient, "%s", a->patient);
    snprintf(v->wound, sizeof v->wound, "%s", a->wound);
    taken_at(a, r->captured_at, v->taken_at, sizeof v->taken_at);
    v->area_mm2 = r->m.area_mm2;
    v->volume_mm3 = r->m.volume_mm3;
    v->max_depth_mm = r->m.max_depth_mm;
    v->mean_depth_mm = r->m.mean_depth_mm;
    v->perimeter_mm = r->m.perimeter_mm;
    v->length_mm = r->m.length_mm;
    v->width_mm = r->m.width_mm;
    v->area_sd = r->sd.area_mm2;
    v->volume_sd = r->sd.volume_mm3;
    v->max_depth_sd = r->sd.max_depth_mm;
    v->perimeter_sd = r->sd.perimeter_mm;
    v->length_sd = r->sd.length_mm;
    v->width_sd = r->sd.width_mm;
    v->projected_area_mm2 = r->m.projected_area_mm2;
    v->bed_area_mm2 = r->m.bed_area_mm2;
    v->raised_volume_mm3 = r->m.raised_volume_mm3;
    v->auto_margin = r->margin.automatic;
    v->valid_fraction = r->quality.valid_fraction;
    v->valid_fraction_in_margin = r->quality.valid_fraction_in_margin;
    v->nwarnings = r->quality.nwarnings;
    if (shot->m.record_bytes <= sizeof v->record) {
        memcpy(v->record, shot->m.record, shot->m.record_bytes);
        v->record_bytes = shot->m.record_bytes;
    }
    /* a capture directory is kept where it is: its absolute path */
    struct stat st;
    char real[PATH_MAX];
    if (stat(a->capture, &st) == 0 && S_ISDIR(st.st_mode) && realpath(a->capture, real) != NULL &&
        strlen(real) < sizeof v->capture_path) {
        snprintf(v->capture_path, sizeof v->capture_path, "%s", real);
    }
    snprintf(v->note, sizeof v->note, "%s", a->note != NULL ? a->note : "");
    fw_cmd_calibration_id(&shot->dev.capture->rig, v->calibration_id, sizeof v->calibration_id);
}

/* a template visit: the template's figures and sd, the hand measurements' sd */
static void fill_manual_visit(const visit_args *a, const fw_template_result *t, fw_visit *v)
{
    memset(v, 0, sizeof *v);
    snprintf(v->patient, sizeof v->patient, "%s", a->patient);
    snprintf(v->wound, sizeof v->wound, "%s", a->wound);
    taken_at(a, "", v->taken_at, sizeof v->taken_at);
    const pde_template *p = &t->t;
    double sd = (double)a->tmpl.ruler_sd_mm;
    v->area_mm2 = (double)p->area_mm2;
    v->volume_mm3 = (double)p->volume_mm3;
    v->max_depth_mm = (double)a->tmpl.depth_mm;
    v->mean_depth_mm = (double)(p->volume_mm3 / p->area_mm2);
    v->perimeter_mm = (double)p->perimeter_mm;
    v->length_mm = (double)a->tmpl.length_mm;
    v->width_mm = (double)a->tmpl.width_mm;
    v->area_sd = (double)p->area_sd_mm2;
    v->volume_sd = (double)p->volume_sd_mm3;
    v->max_depth_sd = sd;
    v->perimeter_sd = (double)p->perimeter_sd_mm;
    v->length_sd = sd;
    v->width_sd = sd;
    v->projected_area_mm2 = NAN;
    v->bed_area_mm2 = (double)p->bed_area_mm2;
    v->raised_volume_mm3 = NAN;
    v->valid_fraction = NAN;
    v->valid_fraction_in_margin = NAN;
    memcpy(v->record, t->record, t->record_bytes);
    v->record_bytes = t->record_bytes;
    snprintf(v->note, sizeof v->note, "%s", a->note != NULL ? a->note : "");
    v->from_template = true;
}

/* the report's JSON object, as fw_report_write_json writes it */
static cJSON *report_json(const fw_report *r)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    if (f == NULL) {
        return NULL;
    }
    int rc = fw_report_write_json(r, f);
    fclose(f);
    cJSON *j = rc == 0 ? cJSON_Parse(buf) : NULL;
    free(buf);
    return j;
}

/* the visit's JSON: the stored visit, what it was measured from (key: "report" or
 * "template"), the trend; printed. Returns the exit status. */
static int print_visit_json(const visit_args *a, int64_t id, const fw_visit *v, const char *key,
                            cJSON *what, const fw_history *h)
{
    cJSON *root = cJSON_CreateObject();
    cJSON_AddStringToObject(root, "format", "woundscan-visit");
    cJSON_AddNumberToObject(root, "version", 1);
    cJSON *jv = cJSON_AddObjectToObject(root, "visit");
    cJSON_AddNumberToObject(jv, "id", (double)id);
    cJSON_AddStringToObject(jv, "patient", v->patient);
    cJSON_AddStringToObject(jv, "wound", v->wound);
    cJSON_AddStringToObject(jv, "taken_at", v->taken_at);
    cJSON_AddStringToObject(jv, "calibration_id", v->calibration_id);
    cJSON_AddStringToObject(jv, "source", v->from_template ? "template" : "scan");
    if (what != NULL) {
        cJSON_AddItemToObject(root, key, what);
    }
    cJSON_AddItemToObject(root, "trend", fw_history_wound_json(h));
    char *text = cJSON_Print(root);
    cJSON_Delete(root);
    int rc = text != NULL && what != NULL && puts(text) >= 0
                 ? 0
                 : fw_cmd_fail(a->capture != NULL ? a->capture : "visit", "could not write the JSON");
    free(text);
    return rc;
}

/* visit --manual: the template, stored, and the trend */
static int manual_visit(const visit_args *a, fw_store *s, const fw_wound *w)
{
    char err[512] = "";
    fw_template_result *t = malloc(sizeof *t);
    fw_visit *v = malloc(sizeof *v);
    int rc = 0;
    if (t == NULL || v == NULL) {
        rc = fw_cmd_fail("visit --manual", "out of memory");
    } else if (fw_template_make(&a->tmpl, t, err, sizeof err) != 0) {
        rc = fw_cmd_fail("visit --manual", err);
    }
    int64_t id = 0;
    fw_history h;
    bool have_h = false;
    if (rc == 0) {
        fill_manual_visit(a, t, v);
        int r = fw_store_add_visit(s, v, w, &id, err, sizeof err);
        if (r == 0) {
            r = fw_history_load(s, w, &h, err, sizeof err);
            have_h = r == 0;
        }
        if (r != 0) {
            rc = fw_cmd_fail(a->db, err);
        }
    }
    if (rc == 0 && a->json) {
        rc = print_visit_json(a, id, v, "template", fw_template_json(&a->tmpl, t), &h);
    } else if (rc == 0) {
        fw_template_write_text(&a->tmpl, t, stdout);
        printf("  stored        visit %lld of patient %s, wound %s (%s), %.10s, source template\n",
               (long long)id, v->patient, v->wound, fw_aetiology_name(w->aetiology), v->taken_at);
        fw_history_write_trend(&h, stdout);
    }
    if (have_h) {
        fw_history_free(&h);
    }
    free(t);
    free(v);
    return rc;
}

int fw_cmd_visit(int argc, char **argv)
{
    for (int i = 2; i < argc; i++) {
        if (strcmp(argv[i], "--help") == 0) {
            fputs("usage:\n", stdout);
            fputs(fw_cmd_usage, stdout);
            fputs(fw_template_usage, stdout);
            return 0;
        }
    }
    visit_args a;
    int u = parse(argc, argv, &a);
    if (u != 0) {
        return u;
    }
    char err[512] = "";
    if (a.date != NULL) {
        /* a future date is refused before the scan (the store refuses it too) */
        time_t now = time(NULL);
        struct tm lt;
        localtime_r(&now, &lt);
        char today[16];
        strftime(today, sizeof today, "%Y-%m-%d", &lt);
        if (strcmp(a.date, today) > 0) {
            snprintf(err, sizeof err, "visit date %s is in the future (today is %s)", a.date, today);
            return fw_cmd_fail(a.db, err);
        }
    }
    /* the store first: a locked or damaged store refuses before the scan */
    fw_store *s = NULL;
    double t_open0 = fw_now_ms();
    if (fw_store_open(a.db, NULL, &s, err, sizeof err) != 0) {
        return fw_cmd_fail(a.db, err);
    }
    fw_wound w;
    int r = fw_store_wound(s, a.patient, a.wound, &w, err, sizeof err);
    double t_open = fw_now_ms() - t_open0;
    bool is_new = r == FW_STORE_ENOENT;
    if (r != 0 && !is_new) {
        fw_store_close(s);
        return fw_cmd_fail(a.db, err);
    }
    if (is_new && a.aetiology < 0) {
        fw_store_close(s);
        snprintf(err, sizeof err, "wound '%s' of patient '%s' is new: give its --aetiology (and --site)",
                 a.wound, a.patient);
        return fw_cmd_fail(a.db, err);
    }
    if (is_new) {
        memset(&w, 0, sizeof w);
        snprintf(w.patient, sizeof w.patient, "%s", a.patient);
        snprintf(w.wound, sizeof w.wound, "%s", a.wound);
        snprintf(w.site, sizeof w.site, "%s", a.site != NULL ? a.site : "");
        snprintf(w.site_snomed, sizeof w.site_snomed, "%s", a.snomed != NULL ? a.snomed : "");
        w.aetiology = a.aetiology;
    } else if (a.aetiology >= 0) {
        w.aetiology = a.aetiology; /* the store refuses a change */
    }
    if (a.manual != NULL) {
        int mrc = manual_visit(&a, s, &w);
        fw_store_close(s);
        return mrc;
    }
    fw_measure_opts mo = fw_measure_defaults();
    mo.auto_margin = a.auto_margin;
    double *xy = NULL;
    if (a.outline != NULL) {
        if (fw_outline_read(a.outline, &xy, &mo.outline_n, err, sizeof err) != 0) {
            fw_store_close(s);
            return fw_cmd_fail("visit --outline", err);
        }
        mo.outline = xy;
    }
    fw_cmd_shot shot;
    if (fw_cmd_measure(a.capture, &mo, &shot, err, sizeof err) != 0) {
        fw_cmd_shot_free(&shot);
        fw_store_close(s);
        free(xy);
        return fw_cmd_fail(a.capture, err[0] ? err : "could not be measured");
    }
    double t0 = fw_now_ms();
    fw_visit v;
    fill_visit(&a, &shot, &v);
    int64_t id = 0;
    r = fw_store_add_visit(s, &v, &w, &id, err, sizeof err);
    fw_history h;
    if (r == 0) {
        r = fw_history_load(s, &w, &h, err, sizeof err);
    }
    double t_store = fw_now_ms() - t0;
    int rc = 0;
    if (r != 0) {
        rc = fw_cmd_fail(a.db, err);
    } else if (a.json) {
        rc = print_visit_json(&a, id, &v, "report", report_json(&shot.m.report), &h);
        fw_history_free(&h);
    } else {
        fw_report_write_text(&shot.m.report, stdout);
        printf("  stored        visit %lld of patient %s, wound %s (%s), %.10s\n", (long long)id,
               v.patient, v.wound, fw_aetiology_name(w.aetiology), v.taken_at);
        fw_history_write_trend(&h, stdout);
        fw_history_free(&h);
    }
    if (rc == 0 && a.timing) {
        fprintf(stderr, "time: measurement %.1f ms; the visit's own: store open %.2f ms, visit stored "
                "and trend %.2f ms\n", shot.total_ms, t_open, t_store);
    }
    fw_cmd_shot_free(&shot);
    fw_store_close(s);
    free(xy);
    return rc;
}
