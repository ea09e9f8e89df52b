/*
 * Report output: JSON through cJSON, and the bedside text.
 */
#include "fw/report.h"
#include "fw/status.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

void fw_report_warn(fw_report *r, const char *warning)
{
    for (int i = 0; i < r->quality.nwarnings; i++) {
        if (strcmp(r->quality.warnings[i], warning) == 0) {
            return;
        }
    }
    if (r->quality.nwarnings < FW_REPORT_MAX_WARNINGS) {
        r->quality.warnings[r->quality.nwarnings++] = warning;
    }
}

void fw_report_derive(fw_report *r)
{
    pde_metrics_derive(&r->m);
    if (r->mass.density_g_cm3 <= 0) {
        r->mass.density_g_cm3 = 1.05;
    }
    r->mass.mass_g = r->mass.density_g_cm3 * r->m.volume_mm3 / 1000.0;
}

/* JSON has no NaN: an unmeasured number is written as null */
static void add_num(cJSON *o, const char *k, double v)
{
    if (isfinite(v)) {
        cJSON_AddNumberToObject(o, k, v);
    } else {
        cJSON_AddNullToObject(o, k);
    }
}

int fw_report_write_json(const fw_report *r, FILE *out)
{
    cJSON *root = cJSON_CreateObject();
    if (root == NULL) {
        return FW_ENOMEM;
    }
    cJSON_AddStringToObject(root, "format", "woundscan-report");
    cJSON_AddNumberToObject(root, "version", 1);
    cJSON_AddStringToObject(root, "capture", r->capture);
    if (r->captured_at[0]) {
        cJSON_AddStringToObject(root, "captured_at", r->captured_at);
    }
    cJSON *jm = cJSON_AddObjectToObject(root, "metrics");
    for (int i = 0; i < PDE_METRIC_COUNT; i++) {
        add_num(jm, pde_metric_keys[i], pde_metric_get(&r->m, i));
    }
    add_num(jm, "mass_g", r->mass.mass_g);
    /* an sd for each figure that has one (the ruler figures have none) */
    cJSON *js = cJSON_AddObjectToObject(root, "sd");
    for (int i = 0; i < PDE_METRIC_GEOMETRIC; i++) {
        if (isfinite(pde_metric_get(&r->sd, i))) {
            add_num(js, pde_metric_keys[i], pde_metric_get(&r->sd, i));
        }
    }
    cJSON *jg = cJSON_AddObjectToObject(root, "margin");
    cJSON_AddStringToObject(jg, "source", r->margin.automatic ? "auto" : "outline");
    cJSON_AddNumberToObject(jg, "vertices", r->margin.vertices);
    if (r->margin.checked) {
        /* the outline against the edge the scan shows */
        cJSON *jt = cJSON_AddObjectToObject(jg, "edge_offset");
        add_num(jt, "mean_mm", r->margin.trace_mean_mm);
        add_num(jt, "rms_mm", r->margin.trace_rms_mm);
        add_num(jt, "max_mm", r->margin.trace_max_mm);
        add_num(jt, "off_fraction", r->margin.off_fraction);
    }
    if (r->margin.proposed != NULL && r->margin.proposed_n >= 3) {
        cJSON *jp = cJSON_AddArrayToObject(jg, "proposed_outline_px");
        for (int k = 0; jp != NULL && k < r->margin.proposed_n; k++) {
            cJSON *pt = cJSON_CreateArray();
            cJSON_AddItemToArray(pt, cJSON_CreateNumber(r->margin.proposed[2 * k]));
            cJSON_AddItemToArray(pt, cJSON_CreateNumber(r->margin.proposed[2 * k + 1]));
            cJSON_AddItemToArray(jp, pt);
        }
    }
    cJSON *jo = cJSON_AddObjectToObject(root, "model");
    cJSON_AddNumberToObject(jo, "modes", r->model.modes);
    add_num(jo, "rms_mm", r->model.rms_mm);
    cJSON_AddNumberToObject(jo, "record_bytes", r->model.record_bytes);
    add_num(jo, "area_mm2", r->model.area_mm2);
    add_num(jo, "volume_mm3", r->model.volume_mm3);
    add_num(jo, "record_rms_mm", r->model.record_rms_mm);
    cJSON *ja = cJSON_AddObjectToObject(root, "mass");
    add_num(ja, "density_g_cm3", r->mass.density_g_cm3);
    add_num(ja, "mass_g", r->mass.mass_g);
    add_num(ja, "solid_mass_g", r->mass.solid_mass_g);
    cJSON *jq = cJSON_AddObjectToObject(root, "quality");
    add_num(jq, "valid_fraction", r->quality.valid_fraction);
    add_num(jq, "valid_fraction_in_margin", r->quality.valid_fraction_in_margin);
    cJSON *jw = cJSON_AddArrayToObject(jq, "warnings");
    for (int i = 0; i < r->quality.nwarnings; i++) {
        cJSON_AddItemToArray(jw, cJSON_CreateString(r->quality.warnings[i]));
    }
    cJSON *jn = cJSON_AddArrayToObject(root, "not_measured");
    cJSON_AddItemToArray(jn, cJSON_CreateString("undermining"));
    cJSON_AddItemToArray(jn, cJSON_CreateString("tunnelling"));
    char *text = cJSON_Print(root);
    cJSON_Delete(root);
    if (text == NULL) {
        return FW_ENOMEM;
    }
    int rc = fputs(text, out) < 0 || fputc('\n', out) == EOF ? FW_EIO : 0;
    free(text);
    return rc;
}

int fw_report_write_text(const fw_report *r, FILE *out)
{
    const fw_metrics *m = &r->m;
    fprintf(out, "WoundScan measurement  %s%s%s\n", r->capture,
            r->captured_at[0] ? "  " : "", r->captured_at);
    fprintf(out, "  margin        %s (%d points)\n",
            r->margin.automatic ? "proposed automatically: confirm it" : "clinician's outline",
            r->margin.vertices);
    if (r->margin.checked) {
        fprintf(out, "                off the scanned edge by %.1f mm RMS, at most %.1f mm%s\n",
                r->margin.trace_rms_mm, r->margin.trace_max_mm,
                r->margin.proposed_n >= 3 ? "; an edge is proposed (see --json)" : "");
    }
    fprintf(out, "  area          %7.2f cm²   ± %.2f\n", m->area_mm2 / 100.0, r->sd.area_mm2 / 100.0);
    fprintf(out, "  volume        %7.2f mL    ± %.3f\n", m->volume_mm3 / 1000.0, r->sd.volume_mm3 / 1000.0);
    if (m->raised_volume_mm3 > 0.5) {
        fprintf(out, "  raised tissue %7.2f mL    (above the skin line, not subtracted)\n",
                m->raised_volume_mm3 / 1000.0);
    }
    fprintf(out, "  max depth     %7.2f cm    ± %.3f\n", m->max_depth_mm / 10.0, r->sd.max_depth_mm / 10.0);
    fprintf(out, "  mean depth    %7.2f cm\n", m->mean_depth_mm / 10.0);
    fprintf(out, "  length        %7.2f cm    (longest extent)\n", m->length_mm / 10.0);
    fprintf(out, "  width         %7.2f cm    (perpendicular to length)\n", m->width_mm / 10.0);
    fprintf(out, "  perimeter     %7.2f cm\n", m->perimeter_mm / 10.0);
    fprintf(out, "  for paper charts: L×W %.2f cm², ellipse %.2f cm², Kundin volume %.2f mL\n",
            m->lxw_mm2 / 100.0, m->ellipse_area_mm2 / 100.0, m->kundin_volume_mm3 / 1000.0);
    if (r->model.modes > 0) {
        fprintf(out, "  PDE model     %d modes, %.2f mm RMS, stored in %d bytes (rebuilds the bed to %.2f mm)\n",
                r->model.modes, r->model.rms_mm, r->model.record_bytes, r->model.record_rms_mm);
        fprintf(out, "                area %.2f cm², volume %.2f mL; mass %.2f g (PDE solid %.2f g)\n",
                r->model.area_mm2 / 100.0, r->model.volume_mm3 / 1000.0, r->mass.mass_g,
                r->mass.solid_mass_g);
    }
    fprintf(out, "  scan quality  %.0f%% valid, %.0f%% inside the margin\n",
            100.0 * r->quality.valid_fraction, 100.0 * r->quality.valid_fraction_in_margin);
    for (int i = 0; i < r->quality.nwarnings; i++) {
        fprintf(out, "  warning: %s\n", r->quality.warnings[i]);
    }
    fprintf(out, "  not measured  undermining, tunnelling (enter by hand)\n");
    return ferror(out) ? FW_EIO : 0;
}
