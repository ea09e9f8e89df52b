/*
 * The outline's uncertainty (issue 15; docs/measurements.md, "The outline's
 * uncertainty"): the reported sd is sharp for a careful trace, a trace that strays from
 * the wound's edge in the scan is measured with a warning and the edge proposed, and one
 * far off is refused with FW_EOFFEDGE. Every scene is the simulator's bowl-plane, whose
 * truth the sim device gives.
 */
#include "testkit.h"
#include "fw/measure.h"
#include "fw/report.h"
#include "fw/scan.h"
#include "fw/status.h"
#include "hal/backend.h"
#include "hal/capture.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct shot {
    int rc;
    char err[512];
    fw_measurement m;
    pde_metrics truth;
} shot;

static const char *const g_strays =
    "the outline strays from the wound's edge in the scan; the edge found is proposed "
    "(margin.proposed_outline_px): check the outline";

/* Measures spec; with dx != 0 the capture's own outline moved by dx pixels. */
static void measure(const char *spec, double dx, shot *out)
{
    memset(out, 0, sizeof *out);
    hal_device dev;
    const hal_backend *be = NULL;
    assert_int_equal(hal_device_open(spec, &dev, &be, out->err, sizeof out->err), 0);
    const hal_capture *cap = dev.capture;
    assert_non_null(cap);
    assert_true(cap->has_truth_metrics);
    assert_true(cap->outline_n >= 3);
    out->truth = cap->truth;
    fw_scan s;
    int rc = fw_scan_run(&dev, NULL, &s, out->err, sizeof out->err);
    assert_int_equal(rc, 0);
    fw_measure_opts mo = fw_measure_defaults();
    double *moved = NULL;
    if (dx != 0) {
        moved = malloc(2 * (size_t)cap->outline_n * sizeof *moved);
        assert_non_null(moved);
        for (int k = 0; k < cap->outline_n; k++) {
            moved[2 * k] = cap->outline[k][0] + dx;
            moved[2 * k + 1] = cap->outline[k][1];
        }
        mo.outline = moved;
        mo.outline_n = cap->outline_n;
    }
    out->rc = fw_measure(&s, cap, &mo, &out->m, out->err, sizeof out->err);
    free(moved);
    fw_scan_free(&s);
    be->close(&dev);
}

static bool warned(const fw_report *r, const char *w)
{
    for (int i = 0; i < r->quality.nwarnings; i++) {
        if (strcmp(r->quality.warnings[i], w) == 0) {
            return true;
        }
    }
    return false;
}

static double sample_sd(const double *x, int n)
{
    double mean = 0, ss = 0;
    for (int i = 0; i < n; i++) {
        mean += x[i] / n;
    }
    for (int i = 0; i < n; i++) {
        ss += (x[i] - mean) * (x[i] - mean);
    }
    return sqrt(ss / (n - 1));
}

/* 20 seeds, a careful nurse's trace (0.2 mm RMS): the mean reported sd of area and of
 * volume within a factor of 2 of the seeds' scatter, and no warning about the outline */
static void test_a_careful_trace_gets_a_sharp_sd(void **state)
{
    (void)state;
    enum { N = 20 };
    double a[N], v[N], sa = 0, sv = 0;
    for (int k = 0; k < N; k++) {
        char spec[128];
        snprintf(spec, sizeof spec, "sim:bowl-plane,seed=%d,jitter=0.2", k + 1);
        shot sh;
        measure(spec, 0, &sh);
        if (sh.rc != 0) {
            fail_msg("%s: refused: %s", spec, sh.err);
        }
        const fw_report *r = &sh.m.report;
        assert_true(r->margin.checked);
        assert_false(warned(r, g_strays));
        a[k] = r->m.area_mm2;
        v[k] = r->m.volume_mm3;
        sa += r->sd.area_mm2 / N;
        sv += r->sd.volume_mm3 / N;
        fw_measurement_free(&sh.m);
    }
    double qa = sa / sample_sd(a, N), qv = sv / sample_sd(v, N);
    if (!(qa >= 0.5 && qa <= 2.0 && qv >= 0.5 && qv <= 2.0)) {
        fail_msg("reported sd / scatter: area %.2f (sd %.3f, scatter %.3f), volume %.2f (sd %.3f, "
                 "scatter %.3f): expected 0.5..2", qa, sa, sample_sd(a, N), qv, sv, sample_sd(v, N));
    }
}

/* a 1 mm RMS trace: measured, warned, the edge proposed, and the sd covers the error */
static void test_a_stray_trace_warns_proposes_the_edge_and_widens_the_sd(void **state)
{
    (void)state;
    shot good, sh;
    measure("sim:bowl-plane,seed=3", 0, &good);
    assert_int_equal(good.rc, 0);
    assert_false(warned(&good.m.report, g_strays));
    assert_null(good.m.report.margin.proposed);
    measure("sim:bowl-plane,seed=3,jitter=1", 0, &sh);
    if (sh.rc != 0) {
        fail_msg("refused: %s", sh.err);
    }
    const fw_report *r = &sh.m.report;
    assert_true(warned(r, g_strays));
    assert_non_null(r->margin.proposed);
    assert_true(r->margin.proposed_n >= 3);
    assert_true(r->margin.trace_rms_mm > 0.5);
    /* the error against the truth within 3 sd, and the sd wider than a good trace's */
    double ev = fabs(r->m.volume_mm3 - sh.truth.volume_mm3), ea = fabs(r->m.area_mm2 - sh.truth.area_mm2);
    if (!(ev <= 3 * r->sd.volume_mm3 && ea <= 3 * r->sd.area_mm2)) {
        fail_msg("volume off by %.1f (sd %.1f), area off by %.1f (sd %.1f)", ev, r->sd.volume_mm3, ea,
                 r->sd.area_mm2);
    }
    assert_true(r->sd.volume_mm3 > 3 * good.m.report.sd.volume_mm3);
    /* the JSON report carries the offsets and the proposed outline */
    FILE *f = tmpfile();
    assert_non_null(f);
    assert_int_equal(fw_report_write_json(r, f), 0);
    long len = ftell(f);
    rewind(f);
    char *text = calloc((size_t)len + 1, 1);
    assert_non_null(text);
    assert_int_equal(fread(text, 1, (size_t)len, f), (size_t)len);
    fclose(f);
    cJSON *root = cJSON_Parse(text);
    free(text);
    assert_non_null(root);
    cJSON *margin = cJSON_GetObjectItemCaseSensitive(root, "margin");
    cJSON *prop = cJSON_GetObjectItemCaseSensitive(margin, "proposed_outline_px");
    assert_true(cJSON_IsArray(prop));
    assert_int_equal(cJSON_GetArraySize(prop), r->margin.proposed_n);
    cJSON *off = cJSON_GetObjectItemCaseSensitive(margin, "edge_offset");
    assert_true(cJSON_IsNumber(cJSON_GetObjectItemCaseSensitive(off, "rms_mm")));
    cJSON_Delete(root);
    fw_measurement_free(&good.m);
    fw_measurement_free(&sh.m);
}

/* a 3 mm RMS trace and an outline moved 40 px: refused, naming the outline */
/* Image motion the frames show (an image shift of 0.1 px a frame, 1.5 px over the
 * sequence; fw/measure.h, "Image motion") widens the area's and the volume's sd so the
 * error stays within 3 sd; without the motion term the volume was 27 sd off */
static void test_image_motion_widens_the_sd(void **state)
{
    (void)state;
    shot still, moved;
    measure("sim:bowl-plane,seed=1", 0, &still);
    assert_int_equal(still.rc, 0);
    measure("sim:bowl-plane,seed=1,shift=0.1/0", 0, &moved);
    if (moved.rc != 0) {
        fail_msg("refused: %s", moved.err);
    }
    const fw_report *r = &moved.m.report;
    double ev = fabs(r->m.volume_mm3 - moved.truth.volume_mm3), ea = fabs(r->m.area_mm2 - moved.truth.area_mm2);
    print_message("image shift 0.1 px a frame: area off %.2f (sd %.2f), volume off %.1f (sd %.1f); "
                  "still: volume sd %.1f\n", ea, r->sd.area_mm2, ev, r->sd.volume_mm3,
                  still.m.report.sd.volume_mm3);
    if (!(ev <= 3 * r->sd.volume_mm3 && ea <= 3 * r->sd.area_mm2)) {
        fail_msg("volume off by %.1f (sd %.1f), area off by %.1f (sd %.1f)", ev, r->sd.volume_mm3, ea,
                 r->sd.area_mm2);
    }
    /* the motion term is there only when the frames moved */
    assert_true(r->sd.volume_mm3 > 3 * still.m.report.sd.volume_mm3);
    fw_measurement_free(&still.m);
    fw_measurement_free(&moved.m);
}

static void test_a_trace_far_off_the_edge_is_refused(void **state)
{
    (void)state;
    shot sh;
    measure("sim:bowl-plane,seed=3,jitter=3", 0, &sh);
    assert_int_equal(sh.rc, FW_EOFFEDGE);
    if (strstr(sh.err, "off the wound's edge") == NULL || strchr(sh.err, '\n') != NULL) {
        fail_msg("expected one line naming the outline, got \"%s\"", sh.err);
    }
    fw_measurement_free(&sh.m);
    measure("sim:bowl-plane,seed=1", 40, &sh);
    assert_int_equal(sh.rc, FW_EOFFEDGE);
    fw_measurement_free(&sh.m);
    /* the check can be turned off: then the moved outline is measured, far off */
    shot off;
    memset(&off, 0, sizeof off);
    hal_device dev;
    const hal_backend *be = NULL;
    assert_int_equal(hal_device_open("sim:bowl-plane,seed=3,jitter=3", &dev, &be, off.err, sizeof off.err), 0);
    fw_scan s;
    assert_int_equal(fw_scan_run(&dev, NULL, &s, off.err, sizeof off.err), 0);
    fw_measure_opts mo = fw_measure_defaults();
    mo.no_edge_check = true;
    assert_int_equal(fw_measure(&s, dev.capture, &mo, &off.m, off.err, sizeof off.err), 0);
    assert_false(off.m.report.margin.checked);
    double ev = fabs(off.m.report.m.volume_mm3 - dev.capture->truth.volume_mm3) / dev.capture->truth.volume_mm3;
    assert_true(ev > 0.05);
    fw_measurement_free(&off.m);
    fw_scan_free(&s);
    be->close(&dev);
}

/* Bowl-plane, seeds 1 to 3 ("sim:bowl-plane,seed=S" + opts), each measured with its own
 * outline: refused or a volume more than 2 sd off the truth fails. With inward set, the
 * inward excursions' gain must also be there (positive, under 1% of the volume). */
static void volumes_within_2_sd(const char *opts, bool inward)
{
    for (int seed = 1; seed <= 3; seed++) {
        char spec[128];
        snprintf(spec, sizeof spec, "sim:bowl-plane,seed=%d%s", seed, opts);
        shot sh;
        measure(spec, 0, &sh);
        if (sh.rc != 0) {
            fail_msg("%s: refused: %s", spec, sh.err);
        }
        const fw_report *r = &sh.m.report;
        double e = r->m.volume_mm3 - sh.truth.volume_mm3;
        if (inward) {
            assert_true(sh.m.inward_mm3 > 0 && sh.m.inward_mm3 < 0.01 * sh.truth.volume_mm3);
        }
        if (!(fabs(e) <= 2 * r->sd.volume_mm3)) {
            fail_msg("%s: volume %.2f mm3 against %.2f: %.2f sd (sd %.3f, inward %.2f mm3), expected "
                     "within 2 sd", spec, (double)r->m.volume_mm3, (double)sh.truth.volume_mm3,
                     e / r->sd.volume_mm3, (double)r->sd.volume_mm3, sh.m.inward_mm3);
        }
        fw_measurement_free(&sh.m);
    }
}

/* The fault-free capture with the true outline: the volume within 2 sd of the truth. The
 * hole filling alone put bowl-plane's shadowed upper wall too shallow (-0.14%, 2.3 sd on
 * seed 1); the shadow's bound (pde_lid_shadow_bound) moves it behind its shadow line. */
static void test_the_fault_free_volume_is_within_2_sd(void **state)
{
    (void)state;
    volumes_within_2_sd("", false);
}

/* A careful trace (0.2 mm RMS) wanders across the edge: inside it cuts bowl-plane's
 * vertical wall off, outside it adds skin with no volume, so it lost 0.28% on average
 * (4.4 sd on seed 1 on main). With the wall it cut off added back (the outline's inward
 * vertices moved onto the edge) the volume is within 2 sd of the truth. */
static void test_a_careful_trace_keeps_the_wall_it_cuts(void **state)
{
    (void)state;
    volumes_within_2_sd(",jitter=0.2", true);
}

/* deep-crater's walls cast wide shadows on its floor: the fill between the rim and the lit
 * floor left the volume 1.5% short (38 sd). Behind the shadow line and halfway to the lit
 * floor continued under the wall, it is within 0.5% and within 2 sd, the sd holding the
 * unseen floor's range; the shadowed pixels moved are counted */
static void test_a_shadowed_floor_is_put_behind_its_shadow_line(void **state)
{
    (void)state;
    shot sh;
    measure("sim:deep-crater,noise=2,seed=1", 0, &sh);
    if (sh.rc != 0) {
        fail_msg("deep-crater: refused: %s", sh.err);
    }
    const fw_report *r = &sh.m.report;
    double e = (r->m.volume_mm3 - sh.truth.volume_mm3) / sh.truth.volume_mm3;
    assert_true(sh.m.shadow_px > 1000);
    assert_true(sh.m.shadow_deepened_px > 0 && sh.m.shadow_deepened_px <= sh.m.shadow_px);
    assert_true(sh.m.shadow_unseen_mm3 > 0);
    double ev = r->m.volume_mm3 - sh.truth.volume_mm3;
    if (!(fabs(e) < 0.005 && fabs(ev) <= 2 * r->sd.volume_mm3)) {
        fail_msg("deep-crater: volume %+.2f%% off (%.1f sd, sd %.1f mm3), expected within 0.5%% and 2 sd",
                 100 * e, ev / r->sd.volume_mm3, (double)r->sd.volume_mm3);
    }
    fw_measurement_free(&sh.m);
}

/* A temporal set's decoder marks SHADOW also where the light is there but too faint for
 * the cue to unwrap the next period (pdecore/sl.h): the shadow's bound is not applied to
 * it (fw_scan.faint_is_shadow), since it moved those lit pixels behind the surface
 * (granulating with fine-cue at level 2: +55% volume, heel-ulcer with wb-fine-cue +49%).
 * Still captures of both are measured within 3% and the bound leaves their pixels alone. */
static void test_a_temporal_sets_faint_pixels_stay_where_the_fill_puts_them(void **state)
{
    (void)state;
    static const char *const specs[] = {"sim:granulating,noise=2,seed=1,patterns=fine-cue",
                                        "sim:heel-ulcer,noise=2,seed=1,patterns=wb-fine-cue"};
    for (int i = 0; i < 2; i++) {
        shot sh;
        measure(specs[i], 0, &sh);
        if (sh.rc != 0) {
            fail_msg("%s: refused: %s", specs[i], sh.err);
        }
        const fw_report *r = &sh.m.report;
        double e = (r->m.volume_mm3 - sh.truth.volume_mm3) / sh.truth.volume_mm3;
        print_message("%s: volume %+.2f%%, %d shadowed pixels moved\n", specs[i], 100 * e,
                      sh.m.shadow_deepened_px);
        assert_int_equal(sh.m.shadow_deepened_px, 0);
        if (!(fabs(e) < 0.03)) {
            fail_msg("%s: volume %+.2f%% off, expected within 3%%", specs[i], 100 * e);
        }
        fw_measurement_free(&sh.m);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_a_trace_far_off_the_edge_is_refused),
        cmocka_unit_test(test_image_motion_widens_the_sd),
        cmocka_unit_test(test_a_stray_trace_warns_proposes_the_edge_and_widens_the_sd),
        cmocka_unit_test(test_a_careful_trace_gets_a_sharp_sd),
        cmocka_unit_test(test_the_fault_free_volume_is_within_2_sd),
        cmocka_unit_test(test_a_careful_trace_keeps_the_wall_it_cuts),
        cmocka_unit_test(test_a_shadowed_floor_is_put_behind_its_shadow_line),
        cmocka_unit_test(test_a_temporal_sets_faint_pixels_stay_where_the_fill_puts_them),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
