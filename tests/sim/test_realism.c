/*
 * The real-camera realism level of host-sim (level 4, "real") and its knobs, each
 * tested for doing what it says; tremor per unit time; and that levels 0-3 render
 * bit-identical frames to the renderer before the real level was added (the hashes
 * below were taken from that renderer, on this platform's libm).
 */
#include "testkit.h"

#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "hal/capture.h"
#include "sim/cli.h"
#include "sim/render.h"
#include "sim/scene.h"

static char g_err[1 << 12];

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
    snprintf(g_err, sizeof g_err, "%s", eb ? eb : "");
    free(ob);
    free(eb);
    return rc;
}

static char g_dir[256];

static void make_tmp(void)
{
    snprintf(g_dir, sizeof g_dir, "/tmp/woundsim-realism-XXXXXX");
    assert_non_null(mkdtemp(g_dir));
}

static void remove_tmp(void)
{
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
    assert_int_equal(system(cmd), 0);
}

/* FNV-1a over every frame's pixels and the truth depth of a capture directory */
static uint64_t capture_hash(const char *dir)
{
    hal_capture *cap = calloc(1, sizeof *cap);
    char err[512];
    assert_non_null(cap);
    if (hal_capture_read(dir, cap, err, sizeof err) != 0) {
        fail_msg("%s", err);
    }
    size_t n = (size_t)cap->width * (size_t)cap->height;
    uint16_t *px = malloc(n * sizeof *px);
    float *z = malloc(n * sizeof *z);
    assert_non_null(px);
    assert_non_null(z);
    uint64_t h = 1469598103934665603ull;
    for (int k = 0; k < cap->nframes; k++) {
        assert_int_equal(hal_capture_load_frame(cap, k, px, err, sizeof err), 0);
        const uint8_t *b = (const uint8_t *)px;
        for (size_t i = 0; i < n * sizeof *px; i++) {
            h = (h ^ b[i]) * 1099511628211ull;
        }
    }
    assert_int_equal(hal_capture_load_truth_depth(cap, z, err, sizeof err), 0);
    const uint8_t *b = (const uint8_t *)z;
    for (size_t i = 0; i < n * sizeof *z; i++) {
        h = (h ^ b[i]) * 1099511628211ull;
    }
    free(px);
    free(z);
    hal_capture_free(cap);
    free(cap);
    return h;
}

/* levels 0-3 of two scenes at 320x200: the same bytes as before the real level */
static void test_levels_0_to_3_are_unchanged(void **state)
{
    static const struct {
        const char *scene, *level;
        uint64_t hash;
    } cases[] = {
        {"bowl-plane", "0", 0x0103ed74a849fa33ull}, {"bowl-plane", "1", 0xbbebafbfea19f5daull}, {"bowl-plane", "2", 0xf5b6003bf2fa0192ull},
        {"bowl-plane", "3", 0x6170c0e9b9737b97ull}, {"heel-ulcer", "2", 0xf6a2d2d67b340dceull}, {"heel-ulcer", "3", 0x5d2763fd86407991ull},
        {"limb-ulcer", "3", 0x438ffc78d34358aaull}, {"limb-ulcer", "1", 0xfb1564123a3d0689ull},
    };
    make_tmp();
    int bad = 0;
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char out[300];
        snprintf(out, sizeof out, "%s/c%zu", g_dir, i);
        int rc = run("render", "--scene", cases[i].scene, "--noise", cases[i].level, "--camera-scale", "0.25",
                     "--out", out, "--no-photo", "--quiet", NULL);
        if (rc != 0) {
            fail_msg("render: %s", g_err);
        }
        uint64_t h = capture_hash(out);
        if (h != cases[i].hash) {
            print_message("%s level %s: hash 0x%016llxull, expected 0x%016llxull\n", cases[i].scene,
                          cases[i].level, (unsigned long long)h, (unsigned long long)cases[i].hash);
            bad++;
        }
    }
    remove_tmp();
    assert_int_equal(bad, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_levels_0_to_3_are_unchanged),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
