/*
 * woundscan template: a PDE wound template from hand measurements (fw/template.h), and
 * the template options and record that `woundscan visit --manual` shares.
 */
#include "fw/cmd.h"
#include "fw/status.h"
#include "fw/template.h"
#include "hal/text.h"
#include "pdecore/model.h"
#include "pdecore/record.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

const char *const fw_template_usage =
    "       woundscan template --length L --width W --depth D [--class [MARGIN-]BED]\n"
    "                 [--roughness R] [--limb-radius MM] [--ruler-sd MM] [--json]\n"
    "         L >= W and D (max depth) in mm; MARGIN ellipse (default) or irregular (with\n"
    "         --roughness 0..0.4, default 0.1); BED bowl (default), crater, abrasion or\n"
    "         slope; --limb-radius: the skin's curvature, the length along the limb;\n"
    "         --ruler-sd: sd of each hand measurement (default 1 mm)\n";

void fw_template_defaults(pde_template_input *in)
{
    memset(in, 0, sizeof *in);
    in->margin = PDE_TEMPLATE_ELLIPSE;
    in->bed = PDE_TEMPLATE_BOWL;
    in->ruler_sd_mm = (pde_real)FW_TEMPLATE_RULER_SD_MM;
    in->roughness = -1; /* unset: 0.1 for an irregular margin */
}

static int name_index(const char *s, const char *(*name)(int), int n)
{
    for (int k = 0; k < n; k++) {
        if (strcmp(s, name(k)) == 0) {
            return k;
        }
    }
    return -1;
}

/* "MARGIN-BED", "BED" (the margin kept) or "MARGIN" (the bed kept) */
static int parse_class(const char *s, pde_template_input *in)
{
    char buf[64];
    if (strlen(s) >= sizeof buf) {
        return -1;
    }
    snprintf(buf, sizeof buf, "%s", s);
    char *dash = strchr(buf, '-');
    int m = in->margin, b = in->bed;
    if (dash != NULL) {
        *dash = '\0';
        m = name_index(buf, pde_template_margin_name, PDE_TEMPLATE_MARGINS);
        b = name_index(dash + 1, pde_template_bed_name, PDE_TEMPLATE_BEDS);
    } else if (name_index(buf, pde_template_margin_name, PDE_TEMPLATE_MARGINS) >= 0) {
        m = name_index(buf, pde_template_margin_name, PDE_TEMPLATE_MARGINS);
    } else {
        b = name_index(buf, pde_template_bed_name, PDE_TEMPLATE_BEDS);
    }
    if (m < 0 || b < 0) {
        return -1;
    }
    in->margin = m;
    in->bed = b;
    return 0;
}

int fw_template_option(const char *cmd, int argc, char **argv, int *i, pde_template_input *in)
{
    static const struct {
        const char *name;
        double lo, hi;
        size_t off;
    } nums[] = {
        {"--length", 1, 300, offsetof(pde_template_input, length_mm)},
        {"--width", 1, 300, offsetof(pde_template_input, width_mm)},
        {"--depth", 0.05, 100, offsetof(pde_template_input, depth_mm)},
        {"--roughness", 0, 0.4, offsetof(pde_template_input, roughness)},
        {"--limb-radius", 10, 1000, offsetof(pde_template_input, limb_radius_mm)},
        {"--ruler-sd", 0, 50, offsetof(pde_template_input, ruler_sd_mm)},
    };
    const char *o = argv[*i], *v = *i + 1 < argc ? argv[*i + 1] : NULL;
    for (size_t k = 0; k < sizeof nums / sizeof nums[0]; k++) {
        if (strcmp(o, nums[k].name) != 0) {
            continue;
        }
        double x;
        if (v == NULL) {
            return fw_cmd_usage_error(cmd, "missing value of", o);
        }
        if (!hal_parse_number(v, nums[k].lo, nums[k].hi, &x)) {
            char msg[96];
            snprintf(msg, sizeof msg, "%s: expected a number in [%g, %g], not", o, nums[k].lo, nums[k].hi);
            return fw_cmd_usage_error(cmd, msg, v);
        }
        *(pde_real *)((char *)in + nums[k].off) = (pde_real)x;
        (*i)++;
        return 1;
    }
    if (strcmp(o, "--class") == 0) {
        if (v == NULL || parse_class(v, in) != 0) {
            return fw_cmd_usage_error(cmd, "--class: expected [ellipse-|irregular-]bowl|crater|abrasion|slope "
                                           "or ellipse|irregular, not", v != NULL ? v : "nothing");
        }
        (*i)++;
        return 1;
    }
    return 0;
}

int fw_template_parse_lwd(const char *cmd, const char *s, pde_template_input *in)
{
    double v[3];
    const char *p = s;
    for (int k = 0; k < 3; k++) {
        size_t n = hal_scan_number(p, &v[k]);
        if (n == 0 || p[n] != (k < 2 ? ',' : '\0')) {
            return fw_cmd_usage_error(cmd, "--manual: expected L,W,D in mm (three numbers), not", s);
        }
        p += n + (k < 2);
    }
    in->length_mm = (pde_real)v[0];
    in->width_mm = (pde_real)v[1];
    in->depth_mm = (pde_real)v[2];
    return 0;
}

int fw_template_make(const pde_template_input *in0, fw_template_result *out, char *err,
                     size_t errlen)
{
    pde_template_input in = *in0;
    if (in.roughness < 0) {
        in.roughness = in.margin == PDE_TEMPLATE_IRREGULAR ? (pde_real)0.1 : 0;
    }
    if (!(in.length_mm > 0) || !(in.width_mm > 0) || !(in.depth_mm > 0)) {
        return fw_fail(err, errlen, FW_EUSAGE, "a template needs --length, --width and --depth");
    }
    if (in.width_mm > in.length_mm) {
        return fw_fail(err, errlen, FW_EUSAGE, "the width %.4g mm exceeds the length %.4g mm (the length is the longest extent)",
                       (double)in.width_mm, (double)in.length_mm);
    }
    if (in.margin == PDE_TEMPLATE_ELLIPSE && in.roughness > 0) {
        return fw_fail(err, errlen, FW_EUSAGE, "--roughness is for an irregular margin (--class irregular-...)");
    }
    if (in.limb_radius_mm > 0 && (in.depth_mm >= in.limb_radius_mm || in.width_mm > 2 * in.limb_radius_mm)) {
        return fw_fail(err, errlen, FW_EUSAGE, "a wound %.4g mm wide and %.4g mm deep does not fit a limb of radius %.4g mm",
                       (double)in.width_mm, (double)in.depth_mm, (double)in.limb_radius_mm);
    }
    size_t bytes = pde_template_workspace_size();
    void *work = malloc(bytes);
    if (work == NULL) {
        return fw_fail(err, errlen, FW_ENOMEM, "the template's workspace");
    }
    memset(out, 0, sizeof *out);
    int rc = pde_template_build(&in, NULL, work, bytes, &out->t);
    free(work);
    if (rc != 0) {
        return fw_fail(err, errlen, rc, "the template could not be built");
    }
    pde_real coef[2 * PDE_MODEL_COEFS(PDE_TEMPLATE_N)];
    pde_record rec;
    memset(&rec, 0, sizeof rec);
    rec.from_template = 1;
    const pde_bw_patch *pp[2] = {&out->t.bed, &out->t.lid};
    int nc = PDE_MODEL_COEFS(PDE_TEMPLATE_N);
    for (int k = 0; k < 2; k++) {
        rc = pde_model_patch_export(pp[k], coef + k * nc, nc);
        if (rc != 0) {
            return fw_fail(err, errlen, rc, "the template's patches");
        }
        pde_record_patch *p = &rec.patch[k];
        p->n_modes = PDE_TEMPLATE_N;
        p->conditions = PDE_BW_POSITIONAL;
        p->origin_mask = PDE_MODEL_ORIGIN_MASK;
        p->a = PDE_TEMPLATE_A;
        p->s = (pde_real)(1.0 / 3);
        p->t = (pde_real)(2.0 / 3);
        p->coef = coef + k * nc;
    }
    rec.n_patches = 2;
    const pde_template *t = &out->t;
    pde_real sd = in.ruler_sd_mm;
    const struct {
        int key;
        pde_real v;
    } vals[] = {
        {PDE_REC_AREA, t->area_mm2},         {PDE_REC_AREA_SD, t->area_sd_mm2},
        {PDE_REC_BED_AREA, t->bed_area_mm2}, {PDE_REC_VOLUME, t->volume_mm3},
        {PDE_REC_VOLUME_SD, t->volume_sd_mm3}, {PDE_REC_MAX_DEPTH, in.depth_mm},
        {PDE_REC_MAX_DEPTH_SD, sd},          {PDE_REC_MEAN_DEPTH, t->volume_mm3 / t->area_mm2},
        {PDE_REC_PERIMETER, t->perimeter_mm}, {PDE_REC_PERIMETER_SD, t->perimeter_sd_mm},
        {PDE_REC_LENGTH, in.length_mm},      {PDE_REC_LENGTH_SD, sd},
        {PDE_REC_WIDTH, in.width_mm},        {PDE_REC_WIDTH_SD, sd},
        {PDE_REC_MODEL_AREA, t->area_mm2},   {PDE_REC_MODEL_VOLUME, t->volume_mm3},
    };
    for (size_t i = 0; i < sizeof vals / sizeof vals[0]; i++) {
        rec.value[vals[i].key] = vals[i].v;
        rec.present |= 1u << vals[i].key;
    }
    rc = pde_record_encode(&rec, out->record, sizeof out->record, &out->record_bytes);
    if (rc != 0) {
        return fw_fail(err, errlen, rc, "the template's record");
    }
    return 0;
}

static pde_real roughness_of(const pde_template_input *in)
{
    return in->roughness >= 0 ? in->roughness : in->margin == PDE_TEMPLATE_IRREGULAR ? (pde_real)0.1 : 0;
}

cJSON *fw_template_json(const pde_template_input *in, const fw_template_result *r)
{
    cJSON *root = cJSON_CreateObject();
    if (root == NULL) {
        return NULL;
    }
    cJSON_AddStringToObject(root, "format", "woundscan-template");
    cJSON_AddNumberToObject(root, "version", 1);
    cJSON *ji = cJSON_AddObjectToObject(root, "input");
    cJSON_AddNumberToObject(ji, "length_mm", (double)in->length_mm);
    cJSON_AddNumberToObject(ji, "width_mm", (double)in->width_mm);
    cJSON_AddNumberToObject(ji, "depth_mm", (double)in->depth_mm);
    cJSON_AddStringToObject(ji, "margin", pde_template_margin_name(in->margin));
    cJSON_AddStringToObject(ji, "bed", pde_template_bed_name(in->bed));
    cJSON_AddNumberToObject(ji, "roughness", (double)roughness_of(in));
    cJSON_AddNumberToObject(ji, "limb_radius_mm", (double)in->limb_radius_mm);
    cJSON_AddNumberToObject(ji, "ruler_sd_mm", (double)in->ruler_sd_mm);
    const pde_template *t = &r->t;
    const struct {
        const char *k;
        pde_real v;
    } f[] = {
        {"area_mm2", t->area_mm2},         {"area_sd_mm2", t->area_sd_mm2},
        {"volume_mm3", t->volume_mm3},     {"volume_sd_mm3", t->volume_sd_mm3},
        {"perimeter_mm", t->perimeter_mm}, {"perimeter_sd_mm", t->perimeter_sd_mm},
        {"bed_area_mm2", t->bed_area_mm2},
    };
    for (size_t i = 0; i < sizeof f / sizeof f[0]; i++) {
        cJSON_AddNumberToObject(root, f[i].k, (double)f[i].v);
    }
    cJSON_AddNumberToObject(root, "library_train_wounds", pde_template_table_fitted()->train_wounds);
    cJSON *jp = cJSON_AddObjectToObject(root, "patches");
    cJSON_AddNumberToObject(jp, "modes", PDE_TEMPLATE_N);
    cJSON_AddNumberToObject(jp, "a", (double)PDE_TEMPLATE_A);
    const pde_bw_patch *pp[2] = {&t->bed, &t->lid};
    static const char *const names[2] = {"bed", "lid"};
    for (int k = 0; k < 2; k++) {
        pde_real c[PDE_MODEL_COEFS(PDE_TEMPLATE_N)];
        if (pde_model_patch_export(pp[k], c, PDE_MODEL_COEFS(PDE_TEMPLATE_N)) != 0) {
            continue;
        }
        cJSON *arr = cJSON_AddArrayToObject(jp, names[k]);
        for (int i = 0; i < PDE_MODEL_COEFS(PDE_TEMPLATE_N); i++) {
            cJSON_AddItemToArray(arr, cJSON_CreateNumber(round((double)c[i] * 1e6) / 1e6));
        }
    }
    char *hex = malloc(2 * r->record_bytes + 1);
    if (hex != NULL) {
        for (size_t i = 0; i < r->record_bytes; i++) {
            snprintf(hex + 2 * i, 3, "%02x", r->record[i]);
        }
        cJSON_AddStringToObject(root, "record_hex", hex);
        free(hex);
    }
    return root;
}

void fw_template_write_text(const pde_template_input *in, const fw_template_result *r, FILE *f)
{
    const pde_template *t = &r->t;
    fprintf(f, "WoundScan template (from hand measurements, not scanned)\n");
    fprintf(f, "  measured      length %.1f mm, width %.1f mm, max depth %.1f mm (each +- %.1f mm)\n",
            (double)in->length_mm, (double)in->width_mm, (double)in->depth_mm, (double)in->ruler_sd_mm);
    fprintf(f, "  class         %s margin", pde_template_margin_name(in->margin));
    if (in->margin == PDE_TEMPLATE_IRREGULAR) {
        fprintf(f, " (roughness %.2f)", (double)roughness_of(in));
    }
    fprintf(f, ", %s bed", pde_template_bed_name(in->bed));
    if (in->limb_radius_mm > 0) {
        fprintf(f, ", on a limb of radius %.0f mm", (double)in->limb_radius_mm);
    }
    fprintf(f, "\n");
    fprintf(f, "  area          %.1f mm2 (sd %.1f)\n", (double)t->area_mm2, (double)t->area_sd_mm2);
    fprintf(f, "  volume        %.1f mm3 (sd %.1f)\n", (double)t->volume_mm3, (double)t->volume_sd_mm3);
    fprintf(f, "  perimeter     %.1f mm (sd %.1f)\n", (double)t->perimeter_mm, (double)t->perimeter_sd_mm);
    fprintf(f, "  bed area      %.1f mm2\n", (double)t->bed_area_mm2);
    fprintf(f, "  sd            the template library's scatter for the class (%d training wounds) and the ruler's\n",
            pde_template_table_fitted()->train_wounds);
}

int fw_cmd_template(int argc, char **argv)
{
    pde_template_input in;
    fw_template_defaults(&in);
    bool json = false;
    for (int i = 2; i < argc; i++) {
        if (strcmp(argv[i], "--help") == 0) {
            fputs("usage:\n", stdout);
            fputs(fw_template_usage, stdout);
            return 0;
        }
        if (strcmp(argv[i], "--json") == 0) {
            json = true;
            continue;
        }
        int k = fw_template_option("template", argc, argv, &i, &in);
        if (k == 2) {
            return 2;
        }
        if (k == 0) {
            return fw_cmd_usage_error("template", "unexpected argument", argv[i]);
        }
    }
    if (!(in.length_mm > 0) || !(in.width_mm > 0) || !(in.depth_mm > 0)) {
        return fw_cmd_usage_error("template", "give --length, --width and --depth (mm)", NULL);
    }
    char err[256];
    fw_template_result r;
    if (fw_template_make(&in, &r, err, sizeof err) != 0) {
        return fw_cmd_fail("template", err);
    }
    if (!json) {
        fw_template_write_text(&in, &r, stdout);
        return 0;
    }
    cJSON *root = fw_template_json(&in, &r);
    char *text = root != NULL ? cJSON_Print(root) : NULL;
    cJSON_Delete(root);
    int rc = text != NULL && puts(text) >= 0 ? 0 : fw_cmd_fail("template", "could not write the JSON");
    free(text);
    return rc;
}
