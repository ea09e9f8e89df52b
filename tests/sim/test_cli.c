/*
 * The woundsim command line, run in-process: exit status 0/1/2 as docs/measurements.md
 * says, one-line errors, --help on every command, and that render, suite and sheet
 * write what they promise (a capture the reader accepts, with the scene's truth).
 */
#include "testkit.h"

#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "hal/capture.h"
#include "sim/cli.h"
#include "sim/scene.h"
#include "sim/truth.h"

static char g_out[1 << 16], g_err[1 << 12];

/* runs woundsim with the arguments (NULL-terminated) and captures its output */
static int run(const char *first, ...)
{
    char *argv[64];
    int argc = 0;
    argv[argc++] = (char *)"woundsim";
    va_list ap;
    va_start(ap, first);
    for (const char *a = first; a != NULL && argc < 63; a = va_arg(ap, const char *)) {
        argv[argc++] = (char *)a;
    }
    va_end(ap);
    argv[argc] = NULL;
    char *ob = NULL, *eb = NULL;
    size_t on = 0, en = 0;
    FILE *o = open_memstream(&ob, &on), *e = open_memstream(&eb, &en);
    int rc = woundsim_main(argc, argv, o, e);
    fclose(o);
    fclose(e);
    snprintf(g_out, sizeof g_out, "%s", ob ? ob : "");
    snprintf(g_err, sizeof g_err, "%s", eb ? eb : "");
    free(ob);
    free(eb);
    return rc;
}

static void expect(int rc, int want, const char *needle)
{
    if (rc != want) {
        fail_msg("exit %d, expected %d (stderr: %s)", rc, want, g_err);
    }
    if (want != 0) {
        /* one line */
        size_t n = strlen(g_err);
        assert_true(n > 0 && g_err[n - 1] == '\n');
        assert_null(strchr(g_err, '\n') == g_err + n - 1 ? NULL : strchr(g_err, '\n'));
    }
    if (needle != NULL && strstr(want == 0 ? g_out : g_err, needle) == NULL) {
        fail_msg("output lacks '%s': %s", needle, want == 0 ? g_out : g_err);
    }
}

static char g_dir[64];

static int setup(void **state)
{
    snprintf(g_dir, sizeof g_dir, "/tmp/woundsim-cli-XXXXXX");
    return mkdtemp(g_dir) == NULL ? -1 : 0;
}

static int teardown(void **state)
{
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", g_dir);
    return system(cmd) == 0 ? 0 : -1;
}

static void test_usage_errors_exit_2(void **state)
{
    expect(run(NULL), 2, "expected a command");
    expect(run("fly", NULL), 2, "unknown command");
    expect(run("render", "--out", "/tmp/x", NULL), 2, "--scene is required");
    expect(run("render", "--scene", "plane", NULL), 2, "--out is required");
    expect(run("render", "--scene", "nowhere", "--out", "/tmp/x", NULL), 2, "not a built-in scene");
    expect(run("render", "--scene", "plane", "--out", "/tmp/x", "--noise", "5", NULL), 2, "--noise 5");
    expect(run("render", "--scene", "plane", "--out", "/tmp/x", "--noise", NULL), 2, "missing value");
    expect(run("render", "--scene", "plane", "--out", "/tmp/x", "--seed", "-3", NULL), 2, "--seed");
    expect(run("render", "--scene", "plane", "--out", "/tmp/x", "--radius", "abc", NULL), 2, "--radius abc");
    expect(run("render", "--scene", "plane", "--out", "/tmp/x", "--depth", "90", NULL), 2, "[0.05, 40]");
    expect(run("render", "--scene", "plane", "--out", "/tmp/x", "--surface", "cone", NULL), 2, "--surface cone");
    expect(run("render", "--scene", "plane", "--out", "/tmp/x", "--offset", "3", NULL), 2, "--offset");
    expect(run("render", "--scene", "plane", "--out", "/tmp/x", "--texture", "maybe", NULL), 2, "on or off");
    expect(run("render", "--scene", "plane", "--out", "/tmp/x", "--wobble", "1", NULL), 2, "unknown option");
    expect(run("render", "--scene", "plane", "--out", "/tmp/x", "--trace-jitter", "-1", NULL), 2, "--trace-jitter");
    /* a valid number that makes an impossible scene, given on the command line */
    expect(run("render", "--scene", "limb-ulcer", "--out", "/tmp/x", "--radius", "20", "--depth", "15", NULL), 2,
           "profile.depth_mm");
    expect(run("scenes", "--yaml", NULL), 2, "unknown option");
    expect(run("suite", NULL), 2, "--out is required");
    expect(run("suite", "--out", "/tmp/x", "--seed", "x", NULL), 2, "--seed");
    expect(run("sheet", "--png", "/tmp/x.png", NULL), 2, "CAPTURE is required");
    expect(run("sheet", "/tmp", NULL), 2, "--png is required");
    expect(run("sheet", "/tmp", "--png", "/tmp/x.png", "--cols", "0", NULL), 2, "--cols");
}

static void test_every_command_has_help(void **state)
{
    expect(run("--help", NULL), 0, "render");
    expect(run("help", NULL), 0, "sheet");
    expect(run("render", "--help", NULL), 0, "--trace-jitter");
    expect(run("scenes", "--help", NULL), 0, "built-in");
    expect(run("suite", "--help", NULL), 0, "index.json");
    expect(run("sheet", "--help", NULL), 0, "contact sheet");
}

static void test_scenes_lists_every_builtin(void **state)
{
    expect(run("scenes", NULL), 0, "bowl-plane");
    for (int i = 0; i < sim_scene_builtin_count(); i++) {
        assert_non_null(strstr(g_out, sim_scene_builtin_name(i)));
    }
    expect(run("scenes", "--json", NULL), 0, "\"truth\"");
    assert_non_null(strstr(g_out, "\"volume_mm3\""));
}

static void test_scene_file_errors_exit_1_naming_the_file_and_key(void **state)
{
    char path[128], out[128];
    snprintf(path, sizeof path, "%s/bad.json", g_dir);
    snprintf(out, sizeof out, "%s/never", g_dir);
    FILE *f = fopen(path, "w");
    fputs("{\"builtin\": \"bowl-plane\", \"profile\": {\"depht_mm\": 3}}", f);
    fclose(f);
    expect(run("render", "--scene", path, "--out", out, NULL), 1, "profile.depht_mm: unknown key");
    assert_non_null(strstr(g_err, path));
    f = fopen(path, "w");
    fputs("{\"margin\": {\"kind\": \"ellipse\", \"a_mm\": 70}}", f);
    fclose(f);
    expect(run("render", "--scene", path, "--out", out, NULL), 1, "margin.a_mm");
    f = fopen(path, "w");
    fputs("{not json", f);
    fclose(f);
    expect(run("render", "--scene", path, "--out", out, NULL), 1, "not valid JSON");
    snprintf(path, sizeof path, "%s/missing.json", g_dir);
    expect(run("render", "--scene", path, "--out", out, NULL), 1, "cannot open");
    /* an output path that cannot be a directory */
    snprintf(path, sizeof path, "%s/file", g_dir);
    f = fopen(path, "w");
    fclose(f);
    expect(run("render", "--scene", "plane", "--out", path, "--camera-scale", "0.1", NULL), 1, "not a directory");
    /* sheet of something that is not a capture */
    expect(run("sheet", g_dir, "--png", out, NULL), 1, "capture.json");
}

static void test_render_writes_a_capture_with_the_scene_truth(void **state)
{
    char dir[128], png[128], scene[128];
    snprintf(dir, sizeof dir, "%s/cap", g_dir);
    snprintf(png, sizeof png, "%s/sheet.png", g_dir);
    snprintf(scene, sizeof scene, "%s/scene.json", g_dir);
    FILE *f = fopen(scene, "w");
    fputs("{\"builtin\": \"heel-ulcer\", \"profile\": {\"depth_mm\": 3.5}, \"sensor\": {\"bit_depth\": 12}}", f);
    fclose(f);
    expect(run("render", "--scene", scene, "--out", dir, "--camera-scale", "0.25", "--seed", "4", "--noise", "3",
               "--trace-jitter", "0.3", NULL),
           0, "wrote");
    hal_capture *cap = calloc(1, sizeof *cap);
    char err[512];
    if (hal_capture_read(dir, cap, err, sizeof err) != 0) {
        fail_msg("the reader refused the capture: %s", err);
    }
    assert_int_equal(cap->width, 320);
    assert_int_equal(cap->height, 200);
    assert_int_equal(cap->bit_depth, 12);
    assert_int_equal(cap->nframes, 18);
    assert_true(cap->has_truth_metrics && cap->has_aim && cap->has_body_axis);
    assert_true(cap->outline_n >= 3 && cap->truth_margin_n >= 3);
    assert_true(cap->truth_depth[0] && cap->truth_mask[0] && cap->photo[0]);
    /* the truth is the scene's */
    sim_scene sc;
    assert_ok(sim_scene_load(scene, &sc, err, sizeof err));
    sc.seed = 4;
    sc.sensor.bit_depth = 12;
    assert_ok(sim_scene_prepare(&sc, err, sizeof err));
    sim_truth t;
    assert_ok(sim_truth_compute(&sc, SIM_TRUTH_RES_DEFAULT, 0, &t));
    assert_rel(cap->truth.area_mm2, t.m.area_mm2, 1e-12, 0);
    assert_rel(cap->truth.volume_mm3, t.m.volume_mm3, 1e-12, 0);
    assert_rel(cap->truth.max_depth_mm, t.m.max_depth_mm, 1e-12, 0);
    assert_rel(cap->truth.width_mm, t.m.width_mm, 1e-12, 0);
    /* the mask marks wound pixels; the depth map is finite where the heel is */
    uint8_t *mask = malloc(320 * 200);
    float *depth = malloc(sizeof(float) * 320 * 200);
    assert_ok(hal_capture_load_truth_mask(cap, mask, err, sizeof err));
    assert_ok(hal_capture_load_truth_depth(cap, depth, err, sizeof err));
    long wound = 0, finite = 0;
    for (int p = 0; p < 320 * 200; p++) {
        wound += mask[p] == 255;
        finite += isfinite(depth[p]);
        if (mask[p]) {
            assert_true(isfinite(depth[p]));
        }
    }
    assert_true(wound > 500 && finite > wound && finite < 320 * 200);
    /* the sidecar states the error of each true metric */
    char side[160];
    snprintf(side, sizeof side, "%s/woundsim.json", dir);
    struct stat st;
    assert_int_equal(stat(side, &st), 0);
    /* and the contact sheet is a PNG */
    expect(run("sheet", dir, "--png", png, NULL), 0, NULL);
    f = fopen(png, "rb");
    assert_non_null(f);
    unsigned char sig[8];
    assert_int_equal(fread(sig, 1, 8, f), 8);
    fclose(f);
    assert_memory_equal(sig, "\x89PNG\r\n\x1a\n", 8);
    /* the same arguments give the same frames */
    char dir2[128];
    snprintf(dir2, sizeof dir2, "%s/cap2", g_dir);
    expect(run("render", "--scene", scene, "--out", dir2, "--camera-scale", "0.25", "--seed", "4", "--noise", "3",
               "--trace-jitter", "0.3", "--quiet", NULL),
           0, NULL);
    assert_int_equal(g_out[0], '\0');
    char cmd[700];
    snprintf(cmd, sizeof cmd, "cmp -s %s/frame_007.pgm %s/frame_007.pgm && cmp -s %s/capture.json %s/capture.json",
             dir, dir2, dir, dir2);
    assert_int_equal(system(cmd), 0);
    free(mask);
    free(depth);
    hal_capture_free(cap);
    free(cap);
}

static void test_gray_full_patterns_and_overrides(void **state)
{
    char dir[128];
    snprintf(dir, sizeof dir, "%s/gray", g_dir);
    expect(run("render", "--scene", "bowl-plane", "--out", dir, "--camera-scale", "0.125", "--patterns",
               "gray-full", "--noise", "0", "--depth", "3", "--a", "12", "--margin", "ellipse", "--tilt-x", "10",
               "--no-photo", NULL),
           0, "wrote");
    hal_capture *cap = calloc(1, sizeof *cap);
    char err[512];
    assert_ok(hal_capture_read(dir, cap, err, sizeof err));
    assert_int_equal(cap->nframes, 22);
    assert_int_equal(cap->frames[21].pattern.bit, 0);
    assert_true(cap->frames[21].pattern.inverted);
    assert_string_equal(cap->photo, "");
    assert_rel(cap->truth.volume_mm3, 2 * M_PI * 12 * 10 * 3 / 3.0, 1e-12, 0);
    hal_capture_free(cap);
    free(cap);
}

static void test_suite_writes_indexed_captures(void **state)
{
    char dir[128];
    snprintf(dir, sizeof dir, "%s/suite", g_dir);
    expect(run("suite", "--out", dir, "--quick", "--camera-scale", "0.1", NULL), 0, "wrote 8 captures");
    char path[200];
    snprintf(path, sizeof path, "%s/index.json", dir);
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    static char text[1 << 16];
    size_t n = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[n] = '\0';
    assert_non_null(strstr(text, "\"woundsim-suite\""));
    int count = 0;
    for (const char *p = strstr(text, "\"dir\""); p != NULL; p = strstr(p + 1, "\"dir\"")) {
        count++;
    }
    assert_int_equal(count, 8);
    hal_capture *cap = calloc(1, sizeof *cap);
    char err[512];
    snprintf(path, sizeof path, "%s/04-deep-crater-n2-a", dir);
    if (hal_capture_read(path, cap, err, sizeof err) != 0) {
        fail_msg("%s", err);
    }
    hal_capture_free(cap);
    free(cap);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_usage_errors_exit_2),
        cmocka_unit_test(test_every_command_has_help),
        cmocka_unit_test(test_scenes_lists_every_builtin),
        cmocka_unit_test_setup_teardown(test_scene_file_errors_exit_1_naming_the_file_and_key, setup, teardown),
        cmocka_unit_test_setup_teardown(test_render_writes_a_capture_with_the_scene_truth, setup, teardown),
        cmocka_unit_test_setup_teardown(test_gray_full_patterns_and_overrides, setup, teardown),
        cmocka_unit_test_setup_teardown(test_suite_writes_indexed_captures, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
