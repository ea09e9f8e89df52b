/* The report's JSON has every key of docs/measurements.md and the derived figures. */
#include "testkit.h"
#include "fw/report.h"

#include <cjson/cJSON.h>
#include <stdlib.h>
#include <string.h>

static cJSON *render_json(const fw_report *r)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    assert_non_null(f);
    assert_int_equal(fw_report_write_json(r, f), 0);
    fclose(f);
    cJSON *j = cJSON_Parse(buf);
    free(buf);
    assert_non_null(j);
    return j;
}

static fw_report sample(void)
{
    fw_report r;
    memset(&r, 0, sizeof r);
    strcpy(r.capture, "cap");
    r.m.area_mm2 = 1200.0;
    r.m.volume_mm3 = 3000.0;
    r.m.length_mm = 50.0;
    r.m.width_mm = 30.0;
    r.m.max_depth_mm = 4.0;
    return r;
}

static void test_derived_figures_follow_their_definitions(void **state)
{
    fw_report r = sample();
    fw_report_derive(&r);
    assert_near(r.m.lxw_mm2, 1500.0, 1e-9);
    assert_near(r.m.ellipse_area_mm2, M_PI / 4 * 1500.0, 1e-9);
    assert_near(r.m.kundin_volume_mm3, 0.327 * 50 * 30 * 4, 1e-9);
    assert_near(r.m.mean_depth_mm, 2.5, 1e-12);
    assert_near(r.mass.density_g_cm3, 1.05, 0);
    assert_near(r.mass.mass_g, 3.15, 1e-12);
}

static void test_json_has_every_key_of_the_spec(void **state)
{
    fw_report r = sample();
    fw_report_derive(&r);
    fw_report_warn(&r, "specular highlight on the bed");
    cJSON *j = render_json(&r);
    const char *metrics[] = {"area_mm2", "projected_area_mm2", "bed_area_mm2", "volume_mm3",
                             "raised_volume_mm3", "max_depth_mm", "mean_depth_mm", "perimeter_mm",
                             "length_mm", "width_mm", "lxw_mm2", "ellipse_area_mm2",
                             "kundin_volume_mm3", "mass_g"};
    cJSON *m = cJSON_GetObjectItemCaseSensitive(j, "metrics");
    assert_non_null(m);
    for (size_t i = 0; i < sizeof metrics / sizeof metrics[0]; i++) {
        if (cJSON_GetObjectItemCaseSensitive(m, metrics[i]) == NULL) {
            fail_msg("metrics.%s missing", metrics[i]);
        }
    }
    const char *top[] = {"format", "version", "capture", "sd", "margin", "model", "mass",
                         "quality", "not_measured"};
    for (size_t i = 0; i < sizeof top / sizeof top[0]; i++) {
        if (cJSON_GetObjectItemCaseSensitive(j, top[i]) == NULL) {
            fail_msg("%s missing", top[i]);
        }
    }
    assert_string_equal(cJSON_GetObjectItemCaseSensitive(j, "format")->valuestring, "woundscan-report");
    assert_near(cJSON_GetObjectItemCaseSensitive(m, "area_mm2")->valuedouble, 1200.0, 0);
    cJSON *w = cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(j, "quality"), "warnings");
    assert_int_equal(cJSON_GetArraySize(w), 1);
    assert_string_equal(cJSON_GetObjectItemCaseSensitive(
                            cJSON_GetObjectItemCaseSensitive(j, "margin"), "source")->valuestring,
                        "outline");
    cJSON_Delete(j);
}

static void test_unmeasured_numbers_are_null_not_nan(void **state)
{
    fw_report r = sample();
    r.model.rms_mm = NAN;
    cJSON *j = render_json(&r);
    cJSON *v = cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(j, "model"), "rms_mm");
    assert_non_null(v);
    assert_true(cJSON_IsNull(v));
    cJSON_Delete(j);
}

static void test_warnings_are_not_repeated(void **state)
{
    fw_report r = sample();
    fw_report_warn(&r, "a");
    fw_report_warn(&r, "a");
    fw_report_warn(&r, "b");
    assert_int_equal(r.quality.nwarnings, 2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_derived_figures_follow_their_definitions),
        cmocka_unit_test(test_json_has_every_key_of_the_spec),
        cmocka_unit_test(test_unmeasured_numbers_are_null_not_nan),
        cmocka_unit_test(test_warnings_are_not_repeated),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
