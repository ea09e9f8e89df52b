/*
 * Faults: the capture's own checks (fw/framecheck.h) on frames made here from analytic
 * patterns, the fault matrix's rule (tools/fmatrix.h) on made-up cells, and the fault
 * matrix itself at its quick size: every knob at its middle strength through the whole
 * measurement of sim:bowl-plane, each cell measured within 5% and 3 sd of the truth or
 * refused with a code that names its cause; and lost frames, retaken by the session or
 * refused naming how they were lost.
 */
#include "testkit.h"
#include "../../tools/fmatrix.h"

#include "fw/framecheck.h"
#include "pdecore/pattern.h"

#include <stdlib.h>
#include <string.h>

#if defined(__has_include)
#if __has_include(<valgrind/valgrind.h>)
#include <valgrind/valgrind.h>
#endif
#endif
#ifndef RUNNING_ON_VALGRIND
#define RUNNING_ON_VALGRIND 0
#endif

enum { W = 256, H = 160, PW = 512, PH = 320, BITS = 10, BLACK = 40, WHITE = 900 };

static uint16_t g_px[W * H];

static hal_frame frame_of(uint16_t *px)
{
    hal_frame f;
    memset(&f, 0, sizeof f);
    f.data = (const uint8_t *)px;
    f.width = W;
    f.height = H;
    f.stride = 2 * W;
    f.size = (size_t)f.stride * H;
    f.format = HAL_PIX_Y16;
    f.bit_depth = BITS;
    f.black_level = 0;
    return f;
}

/* pattern p seen by a camera that maps projector column c = 2 x (+ lag of the light),
 * with the projector's light raised to gamma; p NULL: a blank projector */
static void render(const pde_pattern *p, double gamma, uint16_t *px)
{
    for (int y = 0; y < H; y++) {
        for (int x = 0; x < W; x++) {
            double v = p == NULL ? 0.0 : (double)pde_pattern_value(p, 2 * x);
            double albedo = 0.8 + 0.2 * sin(0.05 * x) * cos(0.07 * y);
            px[y * W + x] = (uint16_t)(BLACK + (WHITE - BLACK) * albedo * pow(v, gamma) + 0.5);
        }
    }
}

static void test_a_band_of_noise_is_damage_and_the_finest_stripes_are_not(void **st)
{
    (void)st;
    /* the finest Gray stripes this camera can see (bit 1 at 2 projector px a camera px):
     * one pixel on, one off */
    pde_pattern g = {PDE_PATTERN_GRAY, PDE_AXIS_X, 1, false, PDE_R(0), 0, 0};
    render(&g, 1.0, g_px);
    hal_frame f = frame_of(g_px);
    assert_false(fw_frame_damaged(&f, NULL, NULL));
    pde_pattern ph = {PDE_PATTERN_PHASE, PDE_AXIS_X, 0, false, PDE_R(32), 4, 1};
    render(&ph, 1.0, g_px);
    assert_false(fw_frame_damaged(&f, NULL, NULL));
    /* three rows of noise: too few to tell from an image */
    uint64_t r = 12345;
    for (int y = 50; y < 53; y++) {
        for (int x = 0; x < W; x++) {
            r = r * 6364136223846793005ull + 1442695040888963407ull;
            g_px[y * W + x] = (uint16_t)((r >> 33) % 1024);
        }
    }
    assert_false(fw_frame_damaged(&f, NULL, NULL));
    for (int y = 53; y < 70; y++) {
        for (int x = 0; x < W; x++) {
            r = r * 6364136223846793005ull + 1442695040888963407ull;
            g_px[y * W + x] = (uint16_t)((r >> 33) % 1024);
        }
    }
    int row0 = -1, rows = 0;
    assert_true(fw_frame_damaged(&f, &row0, &rows));
    assert_int_equal(row0, 50);
    assert_int_equal(rows, FW_FC_BAND_ROWS);
    /* noise throughout: no image at all, left to the decoder's judgement */
    for (int i = 0; i < W * H; i++) {
        r = r * 6364136223846793005ull + 1442695040888963407ull;
        g_px[i] = (uint16_t)((r >> 33) % 1024);
    }
    assert_false(fw_frame_damaged(&f, NULL, NULL));
}

/* fw_frame_damaged screens every FW_FC_BAND_ROWS-th row first: a band of exactly that
 * many rows is found wherever it starts, and one row fewer nowhere */
static void test_the_shortest_band_is_found_at_every_row_offset(void **st)
{
    (void)st;
    pde_pattern ph = {PDE_PATTERN_PHASE, PDE_AXIS_X, 0, false, PDE_R(32), 4, 1};
    static uint16_t clean[W * H];
    render(&ph, 1.0, clean);
    uint64_t r = 777;
    for (int len = FW_FC_BAND_ROWS - 1; len <= FW_FC_BAND_ROWS; len++) {
        for (int start = 40; start < 40 + 2 * FW_FC_BAND_ROWS; start++) {
            memcpy(g_px, clean, sizeof clean);
            for (int y = start; y < start + len; y++) {
                for (int x = 0; x < W; x++) {
                    r = r * 6364136223846793005ull + 1442695040888963407ull;
                    g_px[y * W + x] = (uint16_t)((r >> 33) % 1024);
                }
            }
            hal_frame f = frame_of(g_px);
            int row0 = -1, rows = 0;
            bool found = fw_frame_damaged(&f, &row0, &rows);
            if (found != (len == FW_FC_BAND_ROWS)) {
                fail_msg("a band of %d rows from row %d: %s", len, start, found ? "found" : "missed");
            }
            if (found) {
                assert_int_equal(row0, start);
                assert_int_equal(rows, FW_FC_BAND_ROWS);
            }
        }
    }
}

/* the standard set through a projector whose image comes lag frames late */
static void feed_set(fw_framecheck *fc, int lag, double gamma)
{
    pde_pattern set[64];
    int n = 0;
    assert_int_equal(pde_pattern_standard_set(PW, set, 64, &n), 0);
    static pde_pattern keep[64];
    memcpy(keep, set, sizeof set);
    fc->ctx = NULL;
    assert_int_equal(fw_framecheck_begin(fc, keep, n, W, H, BITS, PW, PH), 0);
    for (int k = 0; k < n; k++) {
        render(k - lag >= 0 ? &keep[k - lag] : NULL, gamma, g_px);
        hal_frame f = frame_of(g_px);
        fw_framecheck_add(fc, &f, k);
    }
}

static void test_a_projector_late_by_k_frames_is_found(void **st)
{
    (void)st;
    fw_framecheck fc;
    memset(&fc, 0, sizeof fc);
    for (int lag = 0; lag <= 4; lag++) {
        feed_set(&fc, lag, 1.0);
        assert_int_equal(fw_framecheck_step(&fc), lag);
    }
    fw_framecheck_free(&fc);
}

static void test_the_projector_gamma_is_read_from_the_phase_frames(void **st)
{
    (void)st;
    fw_framecheck fc;
    memset(&fc, 0, sizeof fc);
    const double gammas[] = {1.0, 1.5, 2.2};
    for (int i = 0; i < 3; i++) {
        feed_set(&fc, 0, gammas[i]);
        double g = 0;
        assert_int_equal(fw_framecheck_gamma(&fc, &g), 0);
        assert_near(g, gammas[i], 0.05);
        /* the same scene in every pattern-free image: no motion */
        double dx = 9, dy = 9;
        assert_int_equal(fw_framecheck_motion(&fc, &dx, &dy), 0);
        assert_near(dx, 0.0, 0.05);
        assert_near(dy, 0.0, 0.05);
    }
    fw_framecheck_free(&fc);
}

/* a temporal set (fine + cue, no references) on a textured scene: the texture moved by
 * shift camera px between the two sequences; the pixels where the light differs
 * between them beyond the noise are rejected, the image motion is measured */
static void render_textured(const pde_pattern *p, double shift, uint16_t *px)
{
    for (int y = 0; y < H; y++) {
        for (int x = 0; x < W; x++) {
            double v = (double)pde_pattern_value(p, 2 * x);
            double u = x - shift;
            double albedo = 0.6 + 0.35 * sin(0.25 * u) * cos(0.2 * y);
            px[y * W + x] = (uint16_t)(BLACK + (WHITE - BLACK) * albedo * v + 0.5);
        }
    }
}

static void test_light_that_moved_between_a_temporal_sets_sequences_is_rejected(void **st)
{
    (void)st;
    static pde_pattern set[16];
    int n = 0;
    assert_int_equal(pde_pattern_named_set("fine-cue", PW, PH, set, 16, &n), 0);
    assert_int_equal(n, 6);
    static int32_t xq[W * H];
    static uint8_t status[W * H];
    fw_framecheck fc;
    memset(&fc, 0, sizeof fc);
    const double shifts[] = {0.0, 2.0};
    uint32_t rej[2] = {0, 0}, cmp[2] = {0, 0};
    double motion[2] = {0, 0};
    for (int i = 0; i < 2; i++) {
        fc.ctx = NULL;
        assert_int_equal(fw_framecheck_begin(&fc, set, n, W, H, BITS, PW, PH), 0);
        for (int k = 0; k < n; k++) {
            render_textured(&set[k], k < 3 ? 0.0 : shifts[i], g_px);
            hal_frame f = frame_of(g_px);
            fw_framecheck_add(&fc, &f, k);
        }
        for (int j = 0; j < W * H; j++) {
            xq[j] = 65536;
            status[j] = PDE_SL_VALID;
        }
        assert_int_equal(fw_framecheck_dc_reject(&fc, 3.0, xq, status, &rej[i], &cmp[i]), 0);
        uint32_t marked = 0;
        for (int j = 0; j < W * H; j++) {
            marked += status[j] == PDE_SL_INCONSISTENT && xq[j] == PDE_SL_X_INVALID;
        }
        assert_int_equal(marked, rej[i]);
        double dx = 0, dy = 0;
        assert_int_equal(fw_framecheck_motion(&fc, &dx, &dy), 0);
        motion[i] = dx;
    }
    print_message("  fine-cue: still %u of %u rejected, moved 2 px %u of %u (motion %.2f px)\n",
                  (unsigned)rej[0], (unsigned)cmp[0], (unsigned)rej[1], (unsigned)cmp[1], motion[1]);
    assert_int_equal(rej[0], 0);
    assert_true(cmp[1] > W * H / 2);
    assert_true(rej[1] > cmp[1] / 10);
    assert_near(motion[0], 0.0, 0.1);
    assert_near(motion[1], 2.0, 0.3);
    /* a set with one phase sequence (the standard set) has no such pair */
    static pde_pattern std[64];
    assert_int_equal(pde_pattern_standard_set(PW, std, 64, &n), 0);
    assert_int_equal(fw_framecheck_begin(&fc, std, n, W, H, BITS, PW, PH), 0);
    assert_int_equal(fw_framecheck_dc_reject(&fc, 3.0, xq, status, NULL, NULL), -1);
    fw_framecheck_free(&fc);
}

/* the rule can fail: cells made up here */
static void test_the_rule_fails_wrong_numbers_and_unnamed_causes(void **st)
{
    (void)st;
    const fm_knob *latency = NULL;
    for (int k = 0; k < FM_NKNOBS; k++) {
        if (strcmp(g_fm_knobs[k].name, "latency") == 0) {
            latency = &g_fm_knobs[k];
        }
    }
    assert_non_null(latency);
    fm_cell c;
    memset(&c, 0, sizeof c);
    c.measured = true;
    c.area_err = 0.01;
    c.vol_err = -0.02;
    c.area_z = 1;
    c.vol_z = 2.9;
    assert_int_equal(fm_judge(latency, &c), FM_RIGHT);
    c.vol_err = -0.051;
    assert_int_equal(fm_judge(latency, &c), FM_WRONG);
    c.vol_err = 0.0;
    c.vol_z = 3.1;
    assert_int_equal(fm_judge(latency, &c), FM_WRONG);
    memset(&c, 0, sizeof c);
    c.rc = FW_ECOVERAGE; /* "only 0% could be decoded": true, but not the cause */
    assert_int_equal(fm_judge(latency, &c), FM_UNNAMED);
    c.rc = HAL_ETIMEDOUT;
    assert_int_equal(fm_judge(latency, &c), FM_UNNAMED);
    c.rc = FW_ESTEP;
    assert_int_equal(fm_judge(latency, &c), FM_NAMED);
}

/* ---- lost frames: retaken, or refused naming the cause ------------------------------------ */

/* the session's counts of one scan of spec, and its outcome */
static int scan_stats(const char *spec, fw_session_stats *st, char *err, size_t errlen)
{
    hal_device dev;
    const hal_backend *b = NULL;
    int rc = hal_device_open(spec, &dev, &b, err, errlen);
    if (rc != 0) {
        fail_msg("%s: %s", spec, err);
    }
    static fw_scan s;
    rc = fw_scan_run(&dev, NULL, &s, err, errlen);
    *st = s.session;
    if (rc == 0) {
        fw_scan_free(&s);
    }
    b->close(&dev);
    return rc;
}

/* an occasional lost frame (one, at the sixth frame) is retaken and measured right,
 * whatever lost it: the simulator's drop, late and eio, the V4L2 emulator's drop, eio
 * and pollerr */
static void test_an_occasional_lost_frame_is_retaken_and_measured_right(void **st_)
{
    (void)st_;
    static const struct {
        const char *spec;
        int dropped, eio, late;
    } cases[] = {
        {"sim:bowl-plane,seed=1,drop=@5", 1, 0, 0},
        {"sim:bowl-plane,seed=1,late=@5", 0, 0, 1},
        {"sim:bowl-plane,seed=1,eio=@5", 0, 1, 0},
        {"v4l2emu:bowl-plane,seed=1,drop=@5", 1, 0, 0},
        {"v4l2emu:bowl-plane,seed=1,eio=@5", 0, 1, 0},
        {"v4l2emu:bowl-plane,seed=1,pollerr=@5", 0, 1, 0},
    };
    /* under valgrind (make valgrind) the first case only */
    size_t ncases = RUNNING_ON_VALGRIND ? 1 : sizeof cases / sizeof cases[0];
    for (size_t i = 0; i < ncases; i++) {
        fw_session_stats st;
        char err[512] = "";
        int rc = scan_stats(cases[i].spec, &st, err, sizeof err);
        if (rc != 0 || st.retakes != 1 || st.lost_dropped != cases[i].dropped || st.lost_eio != cases[i].eio ||
            st.lost_late != cases[i].late) {
            fail_msg("%s: rc %d (%s), %d retakes, lost %d dropped, %d eio, %d late", cases[i].spec, rc, err,
                     st.retakes, st.lost_dropped, st.lost_eio, st.lost_late);
        }
        fm_cell c;
        fm_run(cases[i].spec, &c);
        if (fm_judge(NULL, &c) != FM_RIGHT) {
            fail_msg("%s: %s %+.1f%% (%.1f sd) area, %+.1f%% (%.1f sd) volume", cases[i].spec, c.why,
                     100 * c.area_err, c.area_z, 100 * c.vol_err, c.vol_z);
        }
    }
}

/* frames lost again and again: refused with FW_ELOST, the line naming how many patterns
 * lost frames and how (before: HAL_EIO, "frames were lost at pattern k") */
static void test_frames_lost_too_often_are_refused_naming_how(void **st_)
{
    (void)st_;
    static const struct {
        const char *spec, *how;
    } cases[] = {
        {"sim:bowl-plane,seed=1,drop=%3", "dropped)"},
        {"sim:bowl-plane,seed=1,late=%3", "late)"},
        {"sim:bowl-plane,seed=1,eio=%3", "with a device I/O error)"},
        {"v4l2emu:bowl-plane,seed=1,eio=%3", "with a device I/O error)"},
    };
    size_t ncases = RUNNING_ON_VALGRIND ? 1 : sizeof cases / sizeof cases[0];
    for (size_t i = 0; i < ncases; i++) {
        fw_session_stats st;
        char err[512] = "";
        int rc = scan_stats(cases[i].spec, &st, err, sizeof err);
        char want[64];
        snprintf(want, sizeof want, "%d of 18 patterns' frames did not arrive (", st.patterns_lost);
        if (rc != FW_ELOST || st.retakes != FW_SESSION_RETAKES || strstr(err, want) == NULL ||
            strstr(err, cases[i].how) == NULL || strstr(err, fw_status_message(FW_ELOST)) == NULL) {
            fail_msg("%s: rc %d, %d retakes: \"%s\"", cases[i].spec, rc, st.retakes, err);
        }
    }
}

/* a retaken frame is later in time: the capture's motion check sees the longer span's
 * motion, so retakes cannot hide a hand that moved (drift 5 mm/s: 12 px without drops) */
static void test_retakes_do_not_hide_motion(void **st_)
{
    (void)st_;
    if (RUNNING_ON_VALGRIND) {
        skip(); /* four scans: minutes under memcheck */
    }
    fm_cell plain, retaken;
    fm_run("sim:bowl-plane,seed=1,drift=5/0/0", &plain);
    fm_run("sim:bowl-plane,seed=1,drift=5/0/0,drop=%9", &retaken);
    assert_int_equal(plain.rc, FW_EMOVED);
    assert_int_equal(retaken.rc, FW_EMOVED);
    assert_true(retaken.motion_px > plain.motion_px + 1.0);
    /* a slow drift stays measurable, retakes or not, and the motion seen grows */
    fm_run("sim:bowl-plane,seed=1,drift=1/0/0", &plain);
    fm_run("sim:bowl-plane,seed=1,drift=1/0/0,drop=%9", &retaken);
    assert_int_equal(fm_judge(NULL, &plain), FM_RIGHT);
    assert_int_equal(fm_judge(NULL, &retaken), FM_RIGHT);
    assert_true(retaken.motion_px > plain.motion_px);
}

static void test_the_quick_fault_matrix_keeps_the_rule(void **st)
{
    (void)st;
    /* under valgrind (make valgrind) a few cells only: the whole matrix would take hours */
    const char *few[] = {"corrupt", "latency", "sync", "pgamma"};
    bool under_valgrind = RUNNING_ON_VALGRIND != 0;
    char spec[320];
    fm_cell c;
    fm_spec(spec, sizeof spec, "bowl-plane", 1, NULL, NULL);
    fm_run(spec, &c);
    assert_true(c.measured);
    assert_int_equal(fm_judge(NULL, &c), FM_RIGHT);
    char bad[4096] = "";
    size_t used = 0;
    int run = 0;
    for (int k = 0; k < FM_NKNOBS; k++) {
        const fm_knob *kb = &g_fm_knobs[k];
        /* known open cases (none now) are not judged */
        if (kb->known != NULL) {
            continue;
        }
        bool pick = !under_valgrind;
        for (size_t i = 0; under_valgrind && i < sizeof few / sizeof few[0]; i++) {
            pick |= strcmp(kb->device, "sim") == 0 && strcmp(kb->name, few[i]) == 0;
        }
        if (!pick) {
            continue;
        }
        fm_spec(spec, sizeof spec, "bowl-plane", 1, kb, kb->value[1]);
        fm_run(spec, &c);
        run++;
        enum fm_verdict v = fm_judge(kb, &c);
        if (v == FM_WRONG || v == FM_UNNAMED) {
            int m = snprintf(bad + used, sizeof bad - used, "\n  %s: %s", spec,
                             v == FM_WRONG ? "" : "refused without naming the cause: ");
            used += m > 0 && (size_t)m < sizeof bad - used ? (size_t)m : 0;
            if (v == FM_WRONG) {
                m = snprintf(bad + used, sizeof bad - used, "measured %+.1f%% (%.1f sd) area, %+.1f%% (%.1f sd) volume",
                             100 * c.area_err, c.area_z, 100 * c.vol_err, c.vol_z);
            } else {
                m = snprintf(bad + used, sizeof bad - used, "%s", c.why);
            }
            used += m > 0 && (size_t)m < sizeof bad - used ? (size_t)m : 0;
        }
    }
    assert_true(run >= (under_valgrind ? 4 : FM_NKNOBS));
    if (bad[0] != '\0') {
        fail_msg("fault-matrix cells that break the rule (a right number or a named cause):%s", bad);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_a_band_of_noise_is_damage_and_the_finest_stripes_are_not),
        cmocka_unit_test(test_the_shortest_band_is_found_at_every_row_offset),
        cmocka_unit_test(test_a_projector_late_by_k_frames_is_found),
        cmocka_unit_test(test_the_projector_gamma_is_read_from_the_phase_frames),
        cmocka_unit_test(test_light_that_moved_between_a_temporal_sets_sequences_is_rejected),
        cmocka_unit_test(test_the_rule_fails_wrong_numbers_and_unnamed_causes),
        cmocka_unit_test(test_an_occasional_lost_frame_is_retaken_and_measured_right),
        cmocka_unit_test(test_frames_lost_too_often_are_refused_naming_how),
        cmocka_unit_test(test_retakes_do_not_hide_motion),
        cmocka_unit_test(test_the_quick_fault_matrix_keeps_the_rule),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
