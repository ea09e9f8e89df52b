/*
 * The scan's refusals name their cause: each decoder cause has its own code and one line
 * with its fraction, the rig's direction comes from the calibration, and a pattern set
 * the decoder refuses is refused with a reason (test_e2e's underexposed capture checks
 * that darkness is named with its fraction).
 */
#include "testkit.h"
#include "fw/measure.h"
#include "fw/scan.h"
#include "hal/backend.h"
#include "hal/capture.h"

#include <stdlib.h>
#include <string.h>

static void test_each_cause_has_a_code_and_a_line_with_its_fraction(void **s)
{
    (void)s;
    static const int causes[] = {PDE_SL_CAUSE_OUT_OF_SYNC, PDE_SL_CAUSE_MOVED, PDE_SL_CAUSE_DARK,
                                 PDE_SL_CAUSE_BLURRED, PDE_SL_CAUSE_SATURATED};
    char lines[5][256];
    int codes[5];
    for (int c = 0; c < 5; c++) {
        pde_sl_verdict v;
        memset(&v, 0, sizeof v);
        v.cause = causes[c];
        v.fraction_q16 = 20316; /* 31% */
        fw_scan_cause_text(&v, lines[c], sizeof lines[c]);
        codes[c] = fw_scan_cause_code(causes[c]);
        if (strstr(lines[c], "31%") == NULL || strchr(lines[c], '\n') != NULL) {
            fail_msg("cause %s: \"%s\" does not give its fraction on one line",
                     pde_sl_cause_name(causes[c]), lines[c]);
        }
        assert_true(codes[c] < 0);
        for (int d = 0; d < c; d++) {
            assert_int_not_equal(codes[c], codes[d]);
            assert_true(strcmp(lines[c], lines[d]) != 0);
        }
    }
    assert_non_null(strstr(lines[1], "moved"));
    assert_non_null(strstr(lines[2], "too dark"));
    /* no cause: no line, no code */
    pde_sl_verdict none;
    memset(&none, 0, sizeof none);
    char out[64] = "x";
    assert_string_equal(fw_scan_cause_text(&none, out, sizeof out), "");
    assert_int_equal(fw_scan_cause_code(PDE_SL_CAUSE_NONE), 0);
}

static void test_the_rig_direction_follows_the_baseline(void **s)
{
    (void)s;
    pde_rig rig;
    memset(&rig, 0, sizeof rig);
    /* projector 56 mm to the camera's left, turned 20 degrees towards it (the capture
     * format's example) and its mirror image */
    const double a = 20.0 * 3.14159265358979 / 180.0;
    const double R[9] = {cos(a), 0, sin(a), 0, 1, 0, -sin(a), 0, cos(a)};
    for (int i = 0; i < 9; i++) {
        rig.R[i] = (pde_real)R[i];
    }
    rig.t[0] = (pde_real)-56.3816;
    rig.t[2] = (pde_real)20.5212;
    int d = fw_scan_x_direction(&rig);
    assert_int_equal(d, 1);
    rig.R[2] = -rig.R[2];
    rig.R[6] = -rig.R[6];
    rig.t[0] = -rig.t[0];
    rig.R[0] = -rig.R[0]; /* a projector that mirrors its columns */
    assert_int_equal(fw_scan_x_direction(&rig), -d);
}

static void test_an_undecodable_set_is_refused_with_a_reason(void **s)
{
    (void)s;
    hal_device dev;
    const hal_backend *be = NULL;
    char err[512] = "";
    assert_int_equal(hal_device_open("sim:plane,seed=1", &dev, &be, err, sizeof err), 0);
    /* a 3-step phase of 32 columns alone: nothing to unwrap it with */
    pde_pattern p[3];
    memset(p, 0, sizeof p);
    for (int k = 0; k < 3; k++) {
        p[k].kind = PDE_PATTERN_PHASE;
        p[k].axis = PDE_AXIS_X;
        p[k].period = 32;
        p[k].steps = 3;
        p[k].step = k;
    }
    const pde_pattern *own = dev.patterns;
    int nown = dev.npatterns;
    dev.patterns = p;
    dev.npatterns = 3;
    fw_scan scan;
    int rc = fw_scan_run(&dev, NULL, &scan, err, sizeof err);
    dev.patterns = own;
    dev.npatterns = nown;
    be->close(&dev);
    assert_int_equal(rc, PDE_EUNSUP);
    if (strstr(err, "does not decode this set") == NULL || strstr(err, "-64") != NULL) {
        fail_msg("expected a reason, not a code; got \"%s\"", err);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_each_cause_has_a_code_and_a_line_with_its_fraction),
        cmocka_unit_test(test_the_rig_direction_follows_the_baseline),
        cmocka_unit_test(test_an_undecodable_set_is_refused_with_a_reason),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
