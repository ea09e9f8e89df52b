/*
 * Hand measurements as PDE templates (fw/template.h, woundscan template, visit --manual):
 * strict parsing of L,W,D and of the template options, the refusals with their reasons,
 * the version-2 record a template visit stores (patches, figures, sd), and a wound whose
 * trend mixes a scanned visit and a manual one in the store.
 */
#include "testkit.h"
#include "fw/cmd.h"
#include "fw/fhir.h"
#include "fw/history.h"
#include "fw/status.h"
#include "fw/store.h"
#include "fw/template.h"
#include "pdecore/model.h"
#include "pdecore/record.h"

#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static void test_lwd_is_three_strict_numbers(void **state)
{
    (void)state;
    pde_template_input in;
    fw_template_defaults(&in);
    assert_int_equal(fw_template_parse_lwd("visit", "30,20.5,4e0", &in), 0);
    assert_true(in.length_mm == 30 && in.width_mm == (pde_real)20.5 && in.depth_mm == 4);
    const char *bad[] = {"30,20", "30,20,5,", "30,20,5,1", " 30,20,5", "30,20,5 ", "0x1e,2,3",
                         "nan,2,3", "30,inf,3", "1e999,2,3", "30;20;5", "", ",,"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        pde_template_input keep = in;
        if (fw_template_parse_lwd("visit", bad[i], &in) != 2) {
            fail_msg("'%s' was accepted as L,W,D", bad[i]);
        }
        assert_memory_equal(&in, &keep, sizeof in);
    }
}

static int option(pde_template_input *in, const char *name, const char *value)
{
    char *argv[] = {"woundscan", "template", (char *)name, (char *)value, NULL};
    int i = 2;
    int k = fw_template_option("template", value != NULL ? 4 : 3, argv, &i, in);
    if (k == 1) {
        assert_int_equal(i, 3);
    }
    return k;
}

static void test_options_parse_strictly(void **state)
{
    (void)state;
    pde_template_input in;
    fw_template_defaults(&in);
    assert_int_equal(in.margin, PDE_TEMPLATE_ELLIPSE);
    assert_int_equal(in.bed, PDE_TEMPLATE_BOWL);
    assert_true(in.ruler_sd_mm == (pde_real)FW_TEMPLATE_RULER_SD_MM);
    assert_int_equal(option(&in, "--class", "irregular-crater"), 1);
    assert_int_equal(in.margin, PDE_TEMPLATE_IRREGULAR);
    assert_int_equal(in.bed, PDE_TEMPLATE_CRATER);
    assert_int_equal(option(&in, "--class", "slope"), 1); /* the bed alone: the margin kept */
    assert_int_equal(in.margin, PDE_TEMPLATE_IRREGULAR);
    assert_int_equal(in.bed, PDE_TEMPLATE_SLOPE);
    assert_int_equal(option(&in, "--class", "ellipse"), 1); /* the margin alone */
    assert_int_equal(in.margin, PDE_TEMPLATE_ELLIPSE);
    assert_int_equal(in.bed, PDE_TEMPLATE_SLOPE);
    assert_int_equal(option(&in, "--roughness", "0.2"), 1);
    assert_true(in.roughness == (pde_real)0.2);
    assert_int_equal(option(&in, "--limb-radius", "45"), 1);
    assert_int_equal(option(&in, "--ruler-sd", "0.5"), 1);
    assert_int_equal(option(&in, "--length", "25"), 1);
    assert_true(in.length_mm == 25);
    const char *bad[][2] = {{"--class", "crater-irregular"}, {"--class", "bowl-"}, {"--class", "-bowl"},
                            {"--class", "Bowl"}, {"--roughness", "0.5"}, {"--roughness", "-0.1"},
                            {"--limb-radius", "5"}, {"--length", "1e999"}, {"--depth", "5mm"},
                            {"--width", "0"}, {"--ruler-sd", "nan"}, {"--class", NULL},
                            {"--depth", NULL}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        if (option(&in, bad[i][0], bad[i][1]) != 2) {
            fail_msg("%s %s was accepted", bad[i][0], bad[i][1] ? bad[i][1] : "(nothing)");
        }
    }
    assert_int_equal(option(&in, "--json", NULL), 0); /* not a template option */
}

static void test_make_refuses_with_a_reason_and_stores_a_version_2_record(void **state)
{
    (void)state;
    pde_template_input in;
    fw_template_defaults(&in);
    char err[256];
    fw_template_result *r = malloc(sizeof *r);
    assert_non_null(r);
    assert_int_equal(fw_template_make(&in, r, err, sizeof err), FW_EUSAGE); /* no L, W, D */
    in.length_mm = 20;
    in.width_mm = 30;
    in.depth_mm = 4;
    assert_int_equal(fw_template_make(&in, r, err, sizeof err), FW_EUSAGE);
    assert_non_null(strstr(err, "exceeds the length"));
    in.width_mm = 15;
    in.roughness = (pde_real)0.1; /* on an ellipse */
    assert_int_equal(fw_template_make(&in, r, err, sizeof err), FW_EUSAGE);
    assert_non_null(strstr(err, "irregular"));
    in.roughness = -1;
    in.limb_radius_mm = 12;
    in.width_mm = 15;
    in.depth_mm = 12.5; /* deeper than the limb's radius */
    assert_int_equal(fw_template_make(&in, r, err, sizeof err), FW_EUSAGE);
    assert_non_null(strstr(err, "limb"));

    fw_template_defaults(&in);
    in.length_mm = 32;
    in.width_mm = 21;
    in.depth_mm = 6;
    in.margin = PDE_TEMPLATE_IRREGULAR; /* roughness unset: 0.1 */
    in.bed = PDE_TEMPLATE_CRATER;
    assert_int_equal(fw_template_make(&in, r, err, sizeof err), 0);
    assert_true(r->t.volume_mm3 > 0 && r->t.area_sd_mm2 > 0 && r->t.volume_sd_mm3 > 0);
    pde_record d;
    static pde_real coef[4 * PDE_RECORD_PATCH_COEFS(PDE_RECORD_MAX_MODES)];
    assert_int_equal(pde_record_decode(r->record, r->record_bytes, &d, coef,
                                       sizeof coef / sizeof coef[0], NULL), 0);
    assert_int_equal(d.version, 2);
    assert_int_equal(d.from_template, 1);
    assert_int_equal(d.n_patches, 2);
    assert_int_equal(d.patch[0].n_modes, PDE_TEMPLATE_N);
    assert_true(d.value[PDE_REC_AREA] == (pde_real)(float)r->t.area_mm2);
    assert_true(d.value[PDE_REC_VOLUME_SD] == (pde_real)(float)r->t.volume_sd_mm3);
    assert_true(d.value[PDE_REC_LENGTH] == 32 && d.value[PDE_REC_MAX_DEPTH_SD] == 1);
    /* the stored bed is the template's, to the record's step */
    pde_bw_patch bed;
    assert_int_equal(pde_model_patch_import(&bed, d.patch[0].a, d.patch[0].n_modes, d.patch[0].coef), 0);
    pde_bw_point a, b;
    int ea = pde_bw_eval(&bed, (pde_real)0.5, 1, &a), eb = pde_bw_eval(&r->t.bed, (pde_real)0.5, 1, &b);
    assert_true(ea == 0 && eb == 0);
    for (int c = 0; c < 3; c++) {
        assert_near(a.X[c], b.X[c], 0.05);
    }
    /* a bigger ruler error: a bigger sd, the same figures */
    in.ruler_sd_mm = 2;
    fw_template_result *r2 = malloc(sizeof *r2);
    assert_non_null(r2);
    assert_int_equal(fw_template_make(&in, r2, err, sizeof err), 0);
    assert_true(r2->t.volume_sd_mm3 > r->t.volume_sd_mm3 && r2->t.area_mm2 == r->t.area_mm2);
    cJSON *j = fw_template_json(&in, r2);
    assert_non_null(j);
    assert_string_equal(cJSON_GetObjectItem(j, "format")->valuestring, "woundscan-template");
    assert_true(cJSON_GetObjectItem(j, "volume_sd_mm3")->valuedouble == (double)r2->t.volume_sd_mm3);
    assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(cJSON_GetObjectItem(j, "patches"), "bed")),
                     PDE_MODEL_COEFS(PDE_TEMPLATE_N));
    cJSON_Delete(j);
    free(r2);
    free(r);
}

static int run(int argc, char **argv)
{
    fflush(stdout);
    return fw_cmd_visit(argc, argv);
}

static void test_a_wound_mixes_scanned_and_manual_visits(void **state)
{
    (void)state;
    char dir[] = "/tmp/ws-template-XXXXXX", db[128], err[256];
    assert_non_null(mkdtemp(dir));
    snprintf(db, sizeof db, "%s/store.db", dir);
    /* a scanned visit, as the scan path stores it */
    fw_store *s = NULL;
    assert_int_equal(fw_store_open(db, NULL, &s, err, sizeof err), 0);
    fw_wound w;
    memset(&w, 0, sizeof w);
    snprintf(w.patient, sizeof w.patient, "P-1");
    snprintf(w.wound, sizeof w.wound, "W-1");
    w.aetiology = FW_AET_VENOUS;
    fw_visit v;
    memset(&v, 0, sizeof v);
    snprintf(v.patient, sizeof v.patient, "P-1");
    snprintf(v.wound, sizeof v.wound, "W-1");
    snprintf(v.taken_at, sizeof v.taken_at, "2026-11-02T10:00:00Z");
    v.area_mm2 = 520;
    v.volume_mm3 = 1900;
    v.max_depth_mm = 5.5;
    v.mean_depth_mm = v.volume_mm3 / v.area_mm2;
    v.perimeter_mm = 84;
    v.length_mm = 32;
    v.width_mm = 21;
    v.area_sd = 2;
    v.volume_sd = 20;
    v.max_depth_sd = v.perimeter_sd = v.length_sd = v.width_sd = 0.2;
    v.projected_area_mm2 = v.bed_area_mm2 = v.raised_volume_mm3 = NAN;
    v.valid_fraction = v.valid_fraction_in_margin = 0.95;
    assert_int_equal(fw_store_add_visit(s, &v, &w, NULL, err, sizeof err), 0);
    fw_store_close(s);
    /* then a week later by hand */
    char *argv[] = {"woundscan", "visit", "--manual", "30,19,5", "--class", "irregular-bowl",
                    "--db", db, "--patient", "P-1", "--wound", "W-1", "--date", "2026-11-09"};
    assert_int_equal(run(14, argv), 0);
    /* refused: a capture and --manual, template options without --manual, bad L,W,D */
    char *both[] = {"woundscan", "visit", "CAPTURE", "--manual", "30,19,5", "--db", db,
                    "--patient", "P-1", "--wound", "W-1"};
    assert_int_equal(run(11, both), 2);
    char *stray[] = {"woundscan", "visit", "CAPTURE", "--class", "crater", "--db", db,
                     "--patient", "P-1", "--wound", "W-1"};
    assert_int_equal(run(11, stray), 2);
    char *badlwd[] = {"woundscan", "visit", "--manual", "30,19", "--db", db, "--patient", "P-1",
                      "--wound", "W-1"};
    assert_int_equal(run(10, badlwd), 2);
    char *wide[] = {"woundscan", "visit", "--manual", "19,30,5", "--db", db, "--patient", "P-1",
                    "--wound", "W-1"};
    assert_int_equal(run(10, wide), 1);

    assert_int_equal(fw_store_open(db, NULL, &s, err, sizeof err), 0);
    fw_history h;
    assert_int_equal(fw_history_load(s, &w, &h, err, sizeof err), 0);
    assert_int_equal(h.n, 2); /* the refused ones stored nothing */
    assert_false(h.visits[0].from_template);
    assert_true(h.visits[1].from_template);
    assert_true(h.visits[1].area_mm2 < 520 && h.visits[1].area_sd > 0);
    assert_true(h.visits[1].length_sd == FW_TEMPLATE_RULER_SD_MM);
    pde_record d;
    assert_int_equal(pde_record_peek(h.visits[1].record, h.visits[1].record_bytes, &(size_t){0}), 0);
    static pde_real coef[4 * PDE_RECORD_PATCH_COEFS(PDE_RECORD_MAX_MODES)];
    assert_int_equal(pde_record_decode(h.visits[1].record, h.visits[1].record_bytes, &d, coef,
                                       sizeof coef / sizeof coef[0], NULL), 0);
    assert_int_equal(d.from_template, 1);
    /* the trend spans both kinds */
    assert_true(h.points[1].day == 7);
    cJSON *j = fw_history_wound_json(&h);
    char *text = cJSON_PrintUnformatted(j);
    assert_non_null(strstr(text, "\"source\":\"template\""));
    assert_non_null(strstr(text, "\"source\":\"scan\""));
    free(text);
    cJSON_Delete(j);
    /* the FHIR export: the manual visit says how it was measured and names no scanner */
    cJSON *b = fw_fhir_bundle("P-1", &h, 1, "2026-11-10T00:00:00Z");
    assert_non_null(b);
    int nobs = 0, ndev = 0, nmethod = 0, nref = 0;
    const cJSON *e;
    cJSON_ArrayForEach(e, cJSON_GetObjectItem(b, "entry"))
    {
        const cJSON *res = cJSON_GetObjectItem(e, "resource");
        const char *type = cJSON_GetObjectItem(res, "resourceType")->valuestring;
        ndev += strcmp(type, "Device") == 0;
        if (strcmp(type, "Observation") == 0) {
            nobs++;
            const cJSON *m = cJSON_GetObjectItem(res, "method");
            nmethod += m != NULL && strstr(cJSON_GetObjectItem(m, "text")->valuestring, "template") != NULL;
            nref += cJSON_GetObjectItem(res, "device") != NULL;
        }
    }
    assert_int_equal(nobs, 2);
    assert_int_equal(nmethod, 1);
    assert_int_equal(nref, 1);
    assert_int_equal(ndev, 1); /* the scanned visit's */
    cJSON_Delete(b);
    fw_history_free(&h);
    fw_store_close(s);
    char cmd[256];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
}

static void test_the_template_command(void **state)
{
    (void)state;
    char *ok[] = {"woundscan", "template", "--length", "30", "--width", "20", "--depth", "5", "--json"};
    fflush(stdout);
    assert_int_equal(fw_cmd_template(9, ok), 0);
    char *missing[] = {"woundscan", "template", "--length", "30", "--width", "20"};
    assert_int_equal(fw_cmd_template(6, missing), 2);
    char *extra[] = {"woundscan", "template", "--length", "30", "--width", "20", "--depth", "5", "x"};
    assert_int_equal(fw_cmd_template(9, extra), 2);
    char *wide[] = {"woundscan", "template", "--length", "20", "--width", "30", "--depth", "5"};
    assert_int_equal(fw_cmd_template(8, wide), 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_lwd_is_three_strict_numbers),
        cmocka_unit_test(test_options_parse_strictly),
        cmocka_unit_test(test_make_refuses_with_a_reason_and_stores_a_version_2_record),
        cmocka_unit_test(test_a_wound_mixes_scanned_and_manual_visits),
        cmocka_unit_test(test_the_template_command),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
