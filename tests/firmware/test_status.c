/*
 * fw/status.h: every code of the three families (pdecore, HAL, firmware) has its own
 * non-empty message without a number, the families' ranges do not collide, unknown
 * codes still get a sentence, fw_fail writes "what: why" safely; and refusals through
 * the session, the measurement and the woundscan command line show the worded cause,
 * never the raw code.
 */
#include "testkit.h"
#include "capfix.h"
#include "fw/measure.h"
#include "fw/scan.h"
#include "fw/session.h"
#include "fw/status.h"
#include "hal/backend.h"
#include "pdecore/pde.h"

#include <ctype.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

static const int pde_codes[] = {PDE_EINVAL, PDE_ENOSPC, PDE_EDOM, PDE_ERANGE, PDE_ESINGULAR,
                                PDE_EDEGEN, PDE_ECONV, PDE_EORDER, PDE_EUNSUP, PDE_ECORRUPT,
                                PDE_EEMPTY};
static const int hal_codes[] = {HAL_EIO, HAL_EAGAIN, HAL_EINTR, HAL_ENOMEM, HAL_EBUSY,
                                HAL_ENODEV, HAL_EINVAL, HAL_ETIMEDOUT, HAL_EEND, HAL_ESTATE,
                                HAL_EFORMAT};

#define NCODES(a) ((int)(sizeof(a) / sizeof((a)[0])))

static bool has_digit(const char *s)
{
    for (; *s; s++) {
        if (isdigit((unsigned char)*s)) {
            return true;
        }
    }
    return false;
}

/* every known code, each value once (-22 is PDE_EINVAL and HAL_EINVAL alike) */
static int all_codes(int *out)
{
    int n = 0;
    const int *lists[2] = {pde_codes, hal_codes};
    const int counts[2] = {NCODES(pde_codes), NCODES(hal_codes)};
    for (int l = 0; l < 2; l++) {
        for (int i = 0; i < counts[l]; i++) {
            bool seen = false;
            for (int j = 0; j < n; j++) {
                seen |= out[j] == lists[l][i];
            }
            if (!seen) {
                out[n++] = lists[l][i];
            }
        }
    }
    for (int c = FW_STATUS_FIRST; c >= FW_STATUS_LAST; c--) {
        out[n++] = c;
    }
    return n;
}

static void test_every_code_has_its_own_message_without_a_number(void **s)
{
    (void)s;
    int codes[64];
    int n = all_codes(codes);
    assert_true(n >= 22 + 5);
    const char *unknown = fw_status_message(-12345);
    for (int i = 0; i < n; i++) {
        const char *m = fw_status_message(codes[i]);
        assert_non_null(m);
        if (strlen(m) < 8) {
            fail_msg("code %d: message \"%s\" is too short to say anything", codes[i], m);
        }
        if (has_digit(m)) {
            fail_msg("code %d: message \"%s\" has a number in it", codes[i], m);
        }
        if (strchr(m, '\n') != NULL) {
            fail_msg("code %d: message is not one line", codes[i]);
        }
        if (strcmp(m, unknown) == 0) {
            fail_msg("code %d has no message of its own (it gets the unknown one)", codes[i]);
        }
        for (int j = 0; j < i; j++) {
            if (strcmp(m, fw_status_message(codes[j])) == 0) {
                fail_msg("codes %d and %d share the message \"%s\"", codes[i], codes[j], m);
            }
        }
    }
    assert_true(strlen(fw_status_message(0)) > 0);
}

static void test_firmware_codes_do_not_collide_with_pdecore_or_hal(void **s)
{
    (void)s;
    assert_true(FW_STATUS_FIRST < 0 && FW_STATUS_LAST <= FW_STATUS_FIRST);
    for (int c = FW_STATUS_FIRST; c >= FW_STATUS_LAST; c--) {
        for (int i = 0; i < NCODES(pde_codes); i++) {
            assert_int_not_equal(c, pde_codes[i]);
        }
        for (int i = 0; i < NCODES(hal_codes); i++) {
            assert_int_not_equal(c, hal_codes[i]);
        }
    }
    /* the one shared value means the same in both families */
    assert_int_equal(PDE_EINVAL, HAL_EINVAL);
}

static void test_unknown_codes_still_give_a_sentence(void **s)
{
    (void)s;
    const int unknown[] = {-1, -2, -299, FW_STATUS_LAST - 1, -399, -100000, 7, 12345};
    for (int i = 0; i < NCODES(unknown); i++) {
        const char *m = fw_status_message(unknown[i]);
        assert_non_null(m);
        assert_true(strlen(m) > 10);
        assert_false(has_digit(m));
        assert_non_null(strchr(m, ' ')); /* words, not a token */
    }
}

static void test_fw_fail_writes_what_and_why_and_returns_the_code(void **s)
{
    (void)s;
    char err[128];
    assert_int_equal(fw_fail(err, sizeof err, PDE_ECONV, "hole filling failed"), PDE_ECONV);
    char want[256];
    snprintf(want, sizeof want, "hole filling failed: %s", fw_status_message(PDE_ECONV));
    assert_string_equal(err, want);
    assert_int_equal(fw_fail(err, sizeof err, FW_ENOMEM, "a %dx%d scan", 640, 400), FW_ENOMEM);
    snprintf(want, sizeof want, "a 640x400 scan: %s", fw_status_message(FW_ENOMEM));
    assert_string_equal(err, want);
    /* truncated, terminated, never past errlen */
    char small[12];
    memset(small, 'x', sizeof small);
    assert_int_equal(fw_fail(small, 8, HAL_ETIMEDOUT, "camera error at pattern %d", 3), HAL_ETIMEDOUT);
    assert_int_equal(strlen(small), 7);
    assert_int_equal(small[8], 'x');
    /* a what that fills the buffer: no separator past the end */
    assert_int_equal(fw_fail(small, 8, HAL_EIO, "%s", "abcdefghijk"), HAL_EIO);
    assert_string_equal(small, "abcdefg");
    /* no buffer at all */
    assert_int_equal(fw_fail(NULL, 0, FW_EIO, "x"), FW_EIO);
}

/* ---- refusals end to end ---------------------------------------------------------------- */

static int refusing_begin(void *ctx, const pde_pattern *p, int n)
{
    (void)ctx;
    (void)p;
    (void)n;
    return PDE_EUNSUP;
}

static int refusing_feed(void *ctx, const hal_frame *f, int k)
{
    (void)ctx;
    (void)f;
    return k == 2 ? PDE_EORDER : 0;
}

static int accepting_begin(void *ctx, const pde_pattern *p, int n)
{
    (void)ctx;
    (void)p;
    (void)n;
    return 0;
}

/* a replayed capture of 12 frames, opened; the caller closes dev and removes dir */
static char *open_fixture(hal_device *dev, const hal_backend **backend)
{
    char *dir = fx_make(12, NULL);
    assert_non_null(dir);
    char spec[4200], err[256];
    snprintf(spec, sizeof spec, "replay:%s", dir);
    if (hal_device_open(spec, dev, backend, err, sizeof err) != 0) {
        fail_msg("%s", err);
    }
    hal_camera_format want = {FX_W, FX_H, HAL_PIX_Y16, FX_BITS};
    assert_int_equal(dev->camera.ops->open(dev->camera.ctx, &want), 0);
    return dir;
}

static void test_a_decoder_refusal_is_worded_not_numbered(void **s)
{
    (void)s;
    hal_device dev;
    const hal_backend *backend = NULL;
    char *dir = open_fixture(&dev, &backend);
    pde_pattern pats[32];
    int np = fx_patterns(pats);
    char err[256] = "";

    fw_sink sink = {refusing_begin, refusing_feed, NULL, NULL};
    int rc = fw_session_run(&dev.camera, &dev.projector, pats, np, NULL, &sink, NULL, err, sizeof err);
    assert_int_equal(rc, PDE_EUNSUP);
    char want[256];
    /* an unsupported set is worded by what the decoder needs (fw/session.h) */
    assert_true(strncmp(err, "the decoder does not decode this set of patterns (", 50) == 0);
    assert_false(has_digit(err));

    fw_sink sink2 = {accepting_begin, refusing_feed, NULL, NULL};
    rc = fw_session_run(&dev.camera, &dev.projector, pats, np, NULL, &sink2, NULL, err, sizeof err);
    assert_int_equal(rc, PDE_EORDER);
    snprintf(want, sizeof want, "frame 2 was refused by the decoder: %s", fw_status_message(PDE_EORDER));
    assert_string_equal(err, want);
    assert_null(strstr(err, "-63"));

    backend->close(&dev);
    fx_done(dir);
}

static void test_a_measurement_refusal_gives_a_firmware_code_and_its_words(void **s)
{
    (void)s;
    /* the fixture's frames are seeded noise, not patterns on a surface: the scan is
     * refused (frames that read as noise, or do not fit the patterns) or decodes too
     * little to measure */
    hal_device dev;
    const hal_backend *backend = NULL;
    char *dir = fx_make(12, NULL);
    assert_non_null(dir);
    char spec[4200], err[512] = "";
    snprintf(spec, sizeof spec, "replay:%s", dir);
    assert_int_equal(hal_device_open(spec, &dev, &backend, err, sizeof err), 0);
    fw_scan scan;
    int rc = fw_scan_run(&dev, NULL, &scan, err, sizeof err);
    if (rc == 0) {
        fw_measurement m;
        memset(&m, 0, sizeof m);
        fw_measure_opts mo = fw_measure_defaults();
        rc = fw_measure(&scan, dev.capture, &mo, &m, err, sizeof err);
        fw_measurement_free(&m);
        fw_scan_free(&scan);
        if (rc == 0) {
            fail_msg("seeded noise was measured");
        }
    }
    if (rc != FW_ESYNC && rc != FW_ECOVERAGE && rc != FW_ENOOUTLINE && rc != FW_EDAMAGED) {
        fail_msg("expected a firmware refusal, got %d: %s", rc, err);
    }
    assert_non_null(strstr(err, rc == FW_ENOOUTLINE ? fw_status_message(rc) : "scan again"));
    assert_null(strchr(err, '\n'));
    assert_null(strstr(err, "(-"));
    backend->close(&dev);
    fx_done(dir);
}

/* woundscan's stderr for args; its exit status in *status */
static char *woundscan_stderr(const char *args, int *status)
{
    const char *bin = "build/bin/woundscan";
    FILE *probe = fopen(bin, "rb");
    if (probe == NULL) {
        skip(); /* built by `make all`, which `make test` runs first */
    }
    fclose(probe);
    char *dir = fx_mkdtemp();
    assert_non_null(dir);
    char cmd[8800], path[4200];
    snprintf(path, sizeof path, "%s/err", dir);
    snprintf(cmd, sizeof cmd, "'%s' %s >/dev/null 2>'%s' </dev/null", bin, args, path);
    int st = system(cmd);
    assert_true(WIFEXITED(st));
    *status = WEXITSTATUS(st);
    size_t len = 0;
    char *text = fx_read_text(path, &len);
    assert_non_null(text);
    fx_rmtree(dir);
    free(dir);
    return text;
}

static void test_woundscan_refusals_show_the_worded_cause(void **s)
{
    (void)s;
    /* a report directory that does not exist: the report's files cannot be written */
    int status = 0;
    char *text = woundscan_stderr("measure sim:bowl-plane,seed=1 --report-dir /nonexistent/dir", &status);
    assert_int_equal(status, 1);
    assert_non_null(strstr(text, "woundscan: "));
    assert_non_null(strstr(text, "No such file or directory"));
    assert_null(strstr(text, "(-"));
    free(text);
    /* an outline that is not a JSON array of points */
    char *dir = fx_mkdtemp();
    assert_non_null(dir);
    char path[4200], args[4400];
    snprintf(path, sizeof path, "%s/outline.json", dir);
    assert_int_equal(fx_write_bytes(path, "{}", 2), 0);
    snprintf(args, sizeof args, "measure sim:bowl-plane,seed=1 --outline '%s'", path);
    text = woundscan_stderr(args, &status);
    assert_int_equal(status, 1);
    assert_non_null(strstr(text, "expected a JSON array"));
    free(text);
    fx_rmtree(dir);
    free(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_code_has_its_own_message_without_a_number),
        cmocka_unit_test(test_firmware_codes_do_not_collide_with_pdecore_or_hal),
        cmocka_unit_test(test_unknown_codes_still_give_a_sentence),
        cmocka_unit_test(test_fw_fail_writes_what_and_why_and_returns_the_code),
        cmocka_unit_test(test_a_decoder_refusal_is_worded_not_numbered),
        cmocka_unit_test(test_a_measurement_refusal_gives_a_firmware_code_and_its_words),
        cmocka_unit_test(test_woundscan_refusals_show_the_worded_cause),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
