/*
 * woundscan's hardware commands from the command line, on this machine (no camera, no
 * projector) and on the emulated V4L2 driver: `devices` says "none found" and exits 0;
 * a live device without calibration or projector is refused saying how to give them;
 * a bad calibration file is refused naming file and key; --save-capture writes a
 * capture whose replay gives the same figures; calibrate-latency --save stores the
 * latency in the calibration file (keeping the rest), and measure then uses it.
 */
#include "testkit.h"

#include <cjson/cJSON.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

static char g_tmp[64];

static const char *bin(void)
{
    const char *b = getenv("WOUNDSCAN_BIN");
    return b != NULL ? b : "build/bin/woundscan";
}

static char *slurp(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        return NULL;
    }
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *s = calloc((size_t)n + 1, 1);
    if (s != NULL && fread(s, 1, (size_t)n, f) != (size_t)n) {
        free(s);
        s = NULL;
    }
    fclose(f);
    return s;
}

/* runs woundscan ARGS (ARGS may use %s for the scratch directory, several times) */
static int cli(char **out, char **err, const char *fmt, ...)
{
    struct stat st;
    if (stat(bin(), &st) != 0) {
        skip(); /* built by `make all`, which `make test` runs first */
    }
    char args[2048], cmd[4096];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(args, sizeof args, fmt, ap);
    va_end(ap);
    snprintf(cmd, sizeof cmd, "'%s' %s >'%s/out' 2>'%s/err' </dev/null", bin(), args, g_tmp, g_tmp);
    int rc = system(cmd);
    assert_true(WIFEXITED(rc));
    char path[128];
    snprintf(path, sizeof path, "%s/out", g_tmp);
    *out = slurp(path);
    snprintf(path, sizeof path, "%s/err", g_tmp);
    *err = slurp(path);
    assert_non_null(*out);
    assert_non_null(*err);
    return WEXITSTATUS(rc);
}

static int lines(const char *s)
{
    int n = 0;
    for (; *s; s++) {
        n += *s == '\n';
    }
    return n;
}

static void expect_refusal(const char *args, const char *says)
{
    char *out, *err;
    int rc = cli(&out, &err, "%s", args);
    if (rc != 1 || lines(err) != 1 || out[0] != '\0' || strstr(err, says) == NULL) {
        fail_msg("woundscan %s: expected status 1 and one line saying \"%s\"; got %d, \"%s\", stdout \"%.100s\"",
                 args, says, rc, err, out);
    }
    free(out);
    free(err);
}

static int setup(void **state)
{
    snprintf(g_tmp, sizeof g_tmp, "/tmp/wshw-XXXXXX");
    if (mkdtemp(g_tmp) == NULL) {
        return -1;
    }
    char path[128];
    snprintf(path, sizeof path, "%s/scene.json", g_tmp);
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        return -1;
    }
    /* bowl-plane at half the camera resolution, to keep the runs short */
    fprintf(f, "{\"builtin\": \"bowl-plane\", \"calibration\": {\"camera\": {\"width\": 640, "
               "\"height\": 400, \"fx\": 700, \"fy\": 700, \"cx\": 319.5, \"cy\": 199.5}}}\n");
    snprintf(path, sizeof path, "%s/empty", g_tmp);
    return fclose(f) == 0 && mkdir(path, 0755) == 0 ? 0 : -1;
}

static int teardown(void **state)
{
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_tmp);
    return system(cmd) == 0 ? 0 : -1;
}

static void test_devices_on_a_machine_without_any(void **state)
{
    char *out, *err;
    assert_int_equal(cli(&out, &err, "devices --dev %s/empty", g_tmp), 0);
    assert_string_equal(out, "none found\n");
    assert_string_equal(err, "");
    free(out);
    free(err);
    assert_int_equal(cli(&out, &err, "devices"), 0); /* this machine's /dev: whatever it has */
    assert_true(out[0] != '\0');
    free(out);
    free(err);
    assert_int_equal(cli(&out, &err, "devices --bogus"), 2);
    free(out);
    free(err);
}

/* the sensor and calibration blocks of a capture, as a calibration file */
static void write_calibration(const char *capture_dir, const char *path, bool with_id)
{
    char mpath[256];
    snprintf(mpath, sizeof mpath, "%s/capture.json", capture_dir);
    char *text = slurp(mpath);
    assert_non_null(text);
    cJSON *root = cJSON_Parse(text);
    free(text);
    assert_non_null(root);
    cJSON *cal = cJSON_CreateObject();
    cJSON_AddItemToObject(cal, "sensor", cJSON_DetachItemFromObject(root, "sensor"));
    cJSON *c = cJSON_DetachItemFromObject(root, "calibration");
    if (!with_id) {
        cJSON_DeleteItemFromObject(c, "id");
    }
    cJSON_AddItemToObject(cal, "calibration", c);
    char *s = cJSON_Print(cal);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(s, f);
    fclose(f);
    free(s);
    cJSON_Delete(cal);
    cJSON_Delete(root);
}

static cJSON *metrics_of(const char *json)
{
    cJSON *j = cJSON_Parse(json);
    if (j == NULL) {
        fail_msg("not JSON: %.200s", json);
    }
    return j;
}

static void test_save_capture_replays_to_the_same_figures_and_live_devices_need_a_calibration(void **state)
{
    char *out, *err;
    int rc = cli(&out, &err, "measure v4l2emu:%s/scene.json,fmt=Y10P --json --save-capture %s/cap", g_tmp, g_tmp);
    if (rc != 0) {
        fail_msg("measure --save-capture: status %d: %s", rc, err);
    }
    cJSON *live = metrics_of(out);
    free(out);
    free(err);
    rc = cli(&out, &err, "measure %s/cap --json", g_tmp);
    if (rc != 0) {
        fail_msg("measure of the saved capture: status %d: %s", rc, err);
    }
    cJSON *replay = metrics_of(out);
    free(out);
    free(err);
    cJSON *a = cJSON_GetObjectItem(live, "metrics"), *b = cJSON_GetObjectItem(replay, "metrics");
    assert_non_null(a);
    assert_true(cJSON_Compare(a, b, true)); /* the same pixels, the same figures */
    cJSON_Delete(live);
    cJSON_Delete(replay);
    /* nothing stored is overwritten */
    char args[512];
    snprintf(args, sizeof args, "measure v4l2emu:%s/scene.json --save-capture %s/cap", g_tmp, g_tmp);
    expect_refusal(args, "holds a capture already");

    /* a live camera: calibration, then projector, are asked for */
    expect_refusal("measure v4l2:/dev/video-none", "give --calibration FILE");
    char cal[128], noid[128];
    snprintf(cal, sizeof cal, "%s/cal.json", g_tmp);
    snprintf(noid, sizeof noid, "%s/noid.json", g_tmp);
    char capdir[128];
    snprintf(capdir, sizeof capdir, "%s/cap", g_tmp);
    write_calibration(capdir, cal, true);
    write_calibration(capdir, noid, false);
    snprintf(args, sizeof args, "measure v4l2:/dev/video-none --calibration %s", cal);
    expect_refusal(args, "give --projector fb:/dev/fbN or drm:/dev/dri/cardN");
    snprintf(args, sizeof args, "measure v4l2:/dev/video-none --calibration %s --projector fb:/nonexistent/fb7", cal);
    expect_refusal(args, "/nonexistent/fb7");
    snprintf(args, sizeof args, "measure v4l2:/dev/video-none --calibration %s --projector vga:0", cal);
    expect_refusal(args, "expected fb:/dev/fbN");
    snprintf(args, sizeof args, "measure v4l2:/dev/video-none --calibration %s", noid);
    expect_refusal(args, "calibration.id");
    snprintf(args, sizeof args, "measure v4l2:/dev/video-none --calibration %s/missing.json", g_tmp);
    expect_refusal(args, "missing.json");
    assert_int_equal(cli(&out, &err, "measure v4l2:/dev/video0 --latency-us soon"), 2);
    free(out);
    free(err);
}

static void test_calibrate_latency_saves_into_the_calibration_and_measure_uses_it(void **state)
{
    char *out, *err;
    char cal[128], args[512];
    snprintf(cal, sizeof cal, "%s/cal.json", g_tmp);
    struct stat st;
    if (stat(cal, &st) != 0) {
        skip(); /* written by the previous test */
    }
    /* without the latency the frames are a pattern behind: refused, never numbers */
    snprintf(args, sizeof args, "measure v4l2emu:%s/scene.json,latency=2 --calibration %s", g_tmp, cal);
    expect_refusal(args, "scan again");
    int rc = cli(&out, &err, "calibrate-latency v4l2emu:%s/scene.json,latency=2 --calibration %s --save", g_tmp, cal);
    if (rc != 0) {
        fail_msg("calibrate-latency: status %d: %s", rc, err);
    }
    assert_non_null(strstr(out, "latency: 33334 us (2 frames of 16667 us)"));
    free(out);
    free(err);
    char *text = slurp(cal);
    cJSON *j = cJSON_Parse(text);
    free(text);
    assert_non_null(j);
    assert_int_equal(cJSON_GetObjectItem(j, "projector_latency_us")->valuedouble, 33334);
    assert_non_null(cJSON_GetObjectItem(cJSON_GetObjectItem(j, "calibration"), "id")); /* kept */
    cJSON_Delete(j);
    rc = cli(&out, &err, "measure v4l2emu:%s/scene.json,latency=2 --calibration %s --json", g_tmp, cal);
    if (rc != 0) {
        fail_msg("measure with the saved latency: status %d: %s", rc, err);
    }
    cJSON *m = metrics_of(out);
    double area = cJSON_GetObjectItem(cJSON_GetObjectItem(m, "metrics"), "area_mm2")->valuedouble;
    assert_rel(area, 471.2, 0.02, 1.0); /* the scene's true area, within the 2% target */
    cJSON_Delete(m);
    free(out);
    free(err);
    expect_refusal("calibrate-latency v4l2emu:no-such-scene", "no-such-scene");
    assert_int_equal(cli(&out, &err, "calibrate-latency v4l2emu:bowl-plane --save"), 2);
    free(out);
    free(err);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_devices_on_a_machine_without_any),
        cmocka_unit_test(test_save_capture_replays_to_the_same_figures_and_live_devices_need_a_calibration),
        cmocka_unit_test(test_calibrate_latency_saves_into_the_calibration_and_measure_uses_it),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
