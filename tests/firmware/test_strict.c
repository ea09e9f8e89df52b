/* Strict input everywhere: numbers (hal/text.h) in options, headers and JSON; the
 * outline file, scene files, the capture manifest, the sim device's and the fault
 * wrapper's options, woundsim's command line; and a frame sample over its maxval
 * named by file and pixel when a capture is replayed. Every input is built here. */
#include "testkit.h"
#include "capfix.h"

#include "fw/outline.h"
#include "fw/scan.h"
#include "hal/backend.h"
#include "hal/text.h"
#include "sim/cli.h"
#include "sim/fault.h"
#include "sim/scene.h"

#include <stdbool.h>
#include <stdint.h>

static void test_numbers_parse_strictly(void **state)
{
    (void)state;
    static const struct { const char *s; double v; } good[] = {
        {"1", 1}, {"-0.5", -0.5}, {"+2", 2}, {".5", 0.5}, {"1e3", 1000}, {"1E-3", 1e-3},
        {"0", 0}, {"007", 7}, {"1e-400", 0},
    };
    for (size_t i = 0; i < sizeof good / sizeof good[0]; i++) {
        double v = -99;
        if (!hal_parse_number(good[i].s, -1e9, 1e9, &v) || v != good[i].v) {
            fail_msg("'%s': expected %g, got %s %g", good[i].s, good[i].v, "", v);
        }
    }
    static const char *const bad[] = {"", " 1", "1 ", "nan", "NaN", "inf", "-infinity", "0x10",
                                      "1e999", "-1e999", "1.", "1e", "--1", "1,5", "1.5.2",
                                      "1e+", "e5", ".", "+", "1\n", "1 2"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        double v = 42;
        if (hal_parse_number(bad[i], -1e300, 1e300, &v) || v != 42) {
            fail_msg("'%s' was accepted as a number (%g)", bad[i], v);
        }
    }
    double v = 0;
    assert_false(hal_parse_number("11", 0, 10, &v)); /* out of range */
    assert_int_equal(hal_scan_number("1.5/2", &v), 3);
    assert_true(v == 1.5);
    long long n = 0;
    assert_true(hal_parse_int("-8", -8, 8, &n) && n == -8);
    assert_false(hal_parse_int("1.0", 0, 10, &n));
    assert_false(hal_parse_int("1e3", 0, 10000, &n));
    assert_false(hal_parse_int(" 3", 0, 10, &n));
    assert_false(hal_parse_int("99999999999999999999", 0, INT64_MAX, &n));
    uint64_t u = 0;
    assert_true(hal_parse_u64("18446744073709551615", UINT64_MAX, &u) && u == UINT64_MAX);
    assert_false(hal_parse_u64("18446744073709551616", UINT64_MAX, &u));
    assert_false(hal_parse_u64("-1", UINT64_MAX, &u));
    assert_false(hal_parse_u64("+1", UINT64_MAX, &u));
}

static void expect_json_refused(const char *text, size_t n, const char *needle)
{
    cJSON *root = NULL;
    char err[256] = "";
    int e = hal_json_parse(text, n, "doc.json", &root, err, sizeof err);
    if (e != HAL_EFORMAT || strstr(err, needle) == NULL || strncmp(err, "doc.json: line", 14) != 0) {
        fail_msg("JSON '%.*s': expected a refusal naming doc.json's line and \"%s\", got %d \"%s\"",
                 (int)n, text, needle, e, err);
    }
    cJSON_Delete(root == NULL ? NULL : root);
}

static void test_json_text_is_strict(void **state)
{
    (void)state;
    static const char nul[] = "[1, 2]\0 junk";
    expect_json_refused(nul, sizeof nul - 1, "NUL byte");
    static const char *const cases[][2] = {
        {"[1, 2] junk", "not valid JSON"},
        {"{\"a\": 01}", "not a JSON number"},
        {"{\"a\": +1}", "not a JSON number"},
        {"{\"a\": .5}", "not a JSON number"},
        {"{\"a\": 1.}", "not a JSON number"},
        {"{\"a\": -}", "not a JSON number"},
        {"{\"a\": NaN}", "not valid JSON"},
        {"{\"a\": Infinity}", "not valid JSON"},
        {"{\"a\": \"x\\u0000y\"}", "\\u0000"},
        {"{\"a\": \"\xc3(\"}", "UTF-8"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        expect_json_refused(cases[i][0], strlen(cases[i][0]), cases[i][1]);
    }
    /* grammatical JSON: numbers in strings and keywords are not numbers */
    const char *ok = "{\"e\": \"01 +1 .5\", \"t\": true, \"f\": false, \"n\": null, \"x\": -0.5e-3}";
    cJSON *root = NULL;
    assert_int_equal(hal_json_parse(ok, strlen(ok), "doc.json", &root, NULL, 0), 0);
    assert_true(cJSON_GetObjectItem(root, "x")->valuedouble == -0.5e-3);
    cJSON_Delete(root);
    /* 1e999 is JSON; the reader refuses it at its key (hal_json_finite) */
    assert_int_equal(hal_json_parse("[1e999]", 7, "doc.json", &root, NULL, 0), 0);
    assert_false(hal_json_finite(cJSON_GetArrayItem(root, 0)));
    cJSON_Delete(root);
}

static void expect_outline_refused(const char *text, size_t n, const char *needle)
{
    double *xy = (double *)1;
    int count = -1;
    char err[256] = "";
    if (fw_outline_parse(text, n, "trace.json", &xy, &count, err, sizeof err) == 0) {
        fail_msg("outline '%.*s' was accepted (%d points)", (int)n, text, count);
    }
    assert_null(xy);
    if (strstr(err, "trace.json") == NULL || strstr(err, needle) == NULL) {
        fail_msg("outline '%.*s': expected \"trace.json\" and \"%s\", got \"%s\"", (int)n, text,
                 needle, err);
    }
}

static void test_the_outline_reader_is_strict(void **state)
{
    (void)state;
    const char *good = "[[490, 310], [790.5, 490], [790, 310e0]]";
    double *xy = NULL;
    int count = 0;
    char err[256];
    assert_int_equal(fw_outline_parse(good, strlen(good), "trace.json", &xy, &count, err, sizeof err), 0);
    assert_int_equal(count, 3);
    assert_true(xy[2] == 790.5 && xy[5] == 310);
    free(xy);
    /* a NUL byte: the old reader stopped there and measured the points before it */
    static const char nul[] = "[[490, 310], [790, 490], [790, 310]]\0[[1, 2]]";
    expect_outline_refused(nul, sizeof nul - 1, "NUL byte");
    expect_outline_refused("[[490, 310], [790, 490], [790, 310]] x", 38, "not valid JSON");
    expect_outline_refused("[[490, 310], [790, 490], [790, 1e999]]", 38, "point 2");
    expect_outline_refused("[[490, 310], [790, 490], [790, 0310]]", 37, "not a JSON number");
    expect_outline_refused("[[490, 310], [790, 490]]", 24, "3 to");
    expect_outline_refused("[[490, 310], [790, 490], [790]]", 31, "point 2");
}

static void test_woundscan_refuses_an_outline_file_with_a_nul_byte(void **state)
{
    (void)state;
    const char *bin = getenv("WOUNDSCAN_BIN") ? getenv("WOUNDSCAN_BIN") : "build/bin/woundscan";
    struct stat st;
    if (stat(bin, &st) != 0) {
        skip();
    }
    char *dir = fx_mkdtemp();
    assert_non_null(dir);
    char path[4200], cmd[9000], out[512] = "";
    snprintf(path, sizeof path, "%s/trace.json", dir);
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    static const char nul[] = "[[560, 330], [720, 330], [720, 470], [560, 470]]\0 [[0, 0]]";
    fwrite(nul, 1, sizeof nul - 1, f);
    fclose(f);
    snprintf(cmd, sizeof cmd, "'%s' measure sim:bowl-plane --outline '%s' 2>&1 >/dev/null", bin, path);
    FILE *p = popen(cmd, "r");
    assert_non_null(p);
    size_t got = fread(out, 1, sizeof out - 1, p);
    out[got] = '\0';
    int rc = pclose(p);
    fx_done(dir);
    if (!WIFEXITED(rc) || WEXITSTATUS(rc) != 1 || strstr(out, "NUL byte") == NULL ||
        strstr(out, "trace.json") == NULL) {
        fail_msg("woundscan with an outline holding a NUL: expected status 1 naming the file and the "
                 "NUL byte, got %d \"%s\"", WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, out);
    }
}

static void expect_device_refused(const char *spec, const char *needle)
{
    hal_device dev;
    const hal_backend *b = NULL;
    char err[512] = "";
    if (hal_device_open(spec, &dev, &b, err, sizeof err) == 0) {
        b->close(&dev);
        fail_msg("device '%s' was opened", spec);
    }
    if (strstr(err, needle) == NULL) {
        fail_msg("device '%s': expected \"%s\" in \"%s\"", spec, needle, err);
    }
}

static void test_the_sim_device_options_are_strict(void **state)
{
    (void)state;
    expect_device_refused("sim:bowl-plane,drift=nan/0/0", "drift=nan/0/0");
    expect_device_refused("sim:bowl-plane,drift=1/2/3junk", "drift");
    expect_device_refused("sim:bowl-plane,drift=1/2", "drift");
    expect_device_refused("sim:bowl-plane,jitter=nan", "jitter=nan");
    expect_device_refused("sim:bowl-plane,jitter= 1", "jitter");
    expect_device_refused("sim:bowl-plane,seed=1.5", "seed=1.5");
    expect_device_refused("sim:bowl-plane,noise=0x1", "noise=0x1");
    expect_device_refused("sim:bowl-plane,latency=0.5", "latency=0.5");
    expect_device_refused("sim:bowl-plane,pgamma=1e999", "pgamma");
    static const char *const faults[] = {"drop=nan", "drop=0.5junk", "drop=0.5+", "drop=",
                                         "corrupt=%-3", "corrupt=% 3", "shift=0.5/nan",
                                         "shift=0x1/0", "gain=inf", "gamma=2.2 ", "sync=1.0",
                                         "late_us=1e3", "fseed=-1", "fseed= 7"};
    for (size_t i = 0; i < sizeof faults / sizeof faults[0]; i++) {
        sim_fault_config c;
        sim_fault_config_none(&c);
        char err[256] = "";
        if (sim_fault_parse(&c, faults[i], err, sizeof err) == 0) {
            fail_msg("fault '%s' was accepted", faults[i]);
        }
    }
    sim_fault_config c;
    sim_fault_config_none(&c);
    assert_int_equal(sim_fault_parse(&c, "drop=0.25+@3+%7,shift=0.5/-1,sync=-2,gain=1.5", NULL, 0), 0);
    assert_true(c.drop.prob == 0.25 && c.drop.at == 3 && c.drop.every == 7);
    assert_true(c.shift_px[0] == 0.5 && c.shift_px[1] == -1 && c.sync_offset == -2 && c.gain == 1.5);
}

static void test_scene_json_is_strict(void **state)
{
    (void)state;
    static const char *const cases[][2] = {
        {"{\"builtin\": \"bowl-plane\"} trailing", "not valid JSON"},
        {"{\"builtin\": \"bowl-plane\", \"seed\": 01}", "not a JSON number"},
        {"{\"builtin\": \"bowl-plane\", \"pose\": {\"distance_mm\": 1e999}}", "finite"},
        {"{\"builtin\": \"bowl-plane\", \"seed\": 2, \"seed\": 3}", "given twice"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        sim_scene sc;
        sim_scene_default(&sc);
        char err[256] = "";
        if (sim_scene_from_json(&sc, cases[i][0], err, sizeof err) == 0 ||
            strstr(err, cases[i][1]) == NULL) {
            fail_msg("scene '%s': expected a refusal with \"%s\", got \"%s\"", cases[i][0], cases[i][1], err);
        }
    }
    /* an unknown key with a line break in it (found by fuzz_scene): still one line */
    {
        sim_scene sc;
        sim_scene_default(&sc);
        char err[256] = "";
        const char *js = "{\"builtin\": \"bowl-plane\", \"sensor\": {\"\\tb\\n\\u0007\": 1}}";
        if (sim_scene_from_json(&sc, js, err, sizeof err) == 0 || strchr(err, '\n') != NULL ||
            strstr(err, "sensor.?b??: unknown key") == NULL) {
            fail_msg("an unknown key holding control characters: expected one line naming it, got \"%s\"", err);
        }
    }
    /* a NUL byte in a scene file */
    char *dir = fx_mkdtemp();
    char path[4200];
    snprintf(path, sizeof path, "%s/scene.json", dir);
    FILE *f = fopen(path, "wb");
    static const char nul[] = "{\"builtin\": \"bowl-plane\"}\0{\"seed\": 3}";
    fwrite(nul, 1, sizeof nul - 1, f);
    fclose(f);
    sim_scene sc;
    sim_scene_default(&sc);
    char err[512] = "";
    int e = sim_scene_load(path, &sc, err, sizeof err);
    fx_done(dir);
    if (e == 0 || strstr(err, "NUL byte") == NULL || strstr(err, "scene.json") == NULL) {
        fail_msg("a scene file with a NUL byte: expected a refusal naming it, got %d \"%s\"", e, err);
    }
}

static int woundsim(const char *a, const char *b, char *err, size_t errlen)
{
    char *argv[] = {"woundsim", "render", "--scene", "bowl-plane", "--out", "/nonexistent/x",
                    (char *)a, (char *)b, NULL};
    char *eb = NULL;
    size_t en = 0;
    FILE *o = fopen("/dev/null", "w"), *e = open_memstream(&eb, &en);
    int rc = woundsim_main(8, argv, o, e);
    fclose(o);
    fclose(e);
    snprintf(err, errlen, "%s", eb != NULL ? eb : "");
    free(eb);
    return rc;
}

static void test_woundsim_options_are_strict(void **state)
{
    (void)state;
    static const char *const cases[][2] = {
        {"--seed", " 5"}, {"--seed", "+5"}, {"--seed", "5x"}, {"--camera-scale", "0x0.4p0"},
        {"--camera-scale", "nan"}, {"--trace-jitter", "1 "}, {"--noise", "1.0"},
        {"--depth", "inf"}, {"--offset", "1,nan"}, {"--offset", "1, 2"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char err[512];
        int rc = woundsim(cases[i][0], cases[i][1], err, sizeof err);
        if (rc != 2 || strstr(err, cases[i][0]) == NULL) {
            fail_msg("woundsim render %s '%s': expected status 2 naming the option, got %d \"%s\"",
                     cases[i][0], cases[i][1], rc, err);
        }
    }
}

/* The capture manifest: a number outside JSON's grammar is refused with its line (cJSON
 * alone reads "064" as 64 and "-" as 0) */
static void test_the_manifest_refuses_numbers_outside_json(void **state)
{
    (void)state;
    static const char *const edits[][2] = {
        {"\"bit_depth\":\t10", "\"bit_depth\":\t010"},
        {"\"bit_depth\":\t10", "\"bit_depth\":\t+10"},
        {"\"bit_depth\":\t10", "\"bit_depth\":\t10."},
    };
    for (size_t i = 0; i < sizeof edits / sizeof edits[0]; i++) {
        char *dir = fx_make(22, NULL);
        assert_non_null(dir);
        if (fx_text_replace(dir, edits[i][0], edits[i][1]) != 0) {
            fx_done(dir);
            fail_msg("the manifest has no '%s'", edits[i][0]);
        }
        static hal_capture c;
        char err[512] = "";
        int e = hal_capture_read(dir, &c, err, sizeof err);
        fx_done(dir);
        if (e != HAL_EFORMAT || strstr(err, "capture.json: line") == NULL ||
            strstr(err, "not a JSON number") == NULL) {
            if (e == 0) {
                hal_capture_free(&c);
            }
            fail_msg("manifest with %s: expected a refusal with its line, got %d \"%s\"", edits[i][1], e, err);
        }
    }
}

/* A capture written by code (tests/fixtures/capfix.h) whose frame 7 holds one sample above
 * its maxval: replaying it names the frame's file and the pixel. */
static void test_a_sample_over_maxval_names_the_file_and_the_pixel(void **state)
{
    (void)state;
    char *dir = fx_mkdtemp();
    hal_capture *c = malloc(sizeof *c);
    assert_non_null(c);
    fx_fill(c, 22);
    char err[512] = "";
    assert_int_equal(fx_write_files(dir, c), 0);
    assert_int_equal(hal_capture_write_manifest(dir, c, err, sizeof err), 0);
    /* frame 7's sample at (5, 3), 16 bits big-endian, set to 0xFFFF > 1023 */
    char path[4400];
    snprintf(path, sizeof path, "%s/%s", dir, c->frames[7].file);
    hal_pnm_info info;
    assert_int_equal(hal_pnm_probe(path, &info, err, sizeof err), 0);
    assert_true(info.maxval == (1 << FX_BITS) - 1 && info.maxval > 255);
    FILE *f = fopen(path, "r+b");
    assert_non_null(f);
    assert_int_equal(fseek(f, (long)info.header_bytes + 2L * (3 * FX_W + 5), SEEK_SET), 0);
    fputc(0xFF, f);
    fputc(0xFF, f);
    fclose(f);
    char spec[4200];
    snprintf(spec, sizeof spec, "replay:%s", dir);
    hal_device dev;
    const hal_backend *b = NULL;
    assert_int_equal(hal_device_open(spec, &dev, &b, err, sizeof err), 0);
    fw_scan s;
    int rc = fw_scan_run(&dev, NULL, &s, err, sizeof err);
    if (rc == 0) {
        fw_scan_free(&s);
    }
    b->close(&dev);
    char want_file[300];
    snprintf(want_file, sizeof want_file, "%s", c->frames[7].file);
    hal_capture_free(c);
    free(c);
    fx_done(dir);
    if (rc == 0 || strstr(err, want_file) == NULL || strstr(err, "(5, 3)") == NULL ||
        strstr(err, "65535") == NULL) {
        fail_msg("a sample over maxval in %s at (5, 3): expected the file and the pixel named, got %d \"%s\"",
                 want_file, rc, err);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_numbers_parse_strictly),
        cmocka_unit_test(test_json_text_is_strict),
        cmocka_unit_test(test_the_outline_reader_is_strict),
        cmocka_unit_test(test_woundscan_refuses_an_outline_file_with_a_nul_byte),
        cmocka_unit_test(test_the_sim_device_options_are_strict),
        cmocka_unit_test(test_scene_json_is_strict),
        cmocka_unit_test(test_woundsim_options_are_strict),
        cmocka_unit_test(test_the_manifest_refuses_numbers_outside_json),
        cmocka_unit_test(test_a_sample_over_maxval_names_the_file_and_the_pixel),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
