/*
 * host-sim's healing series (sim/series.h): the model heals unevenly (not a scaled
 * copy of the first margin), at roughly but not exactly the rate K, the depth shrinks
 * with the mean radius; the scene of a day round-trips through its JSON; and `woundsim
 * series` writes visit_NN captures and series.json whose truth is the geometry's, with
 * k_fit_per_day the least-squares slope of its own areas; bad arguments exit 2.
 */
#include "testkit.h"

#include <cjson/cJSON.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "hal/capture.h"
#include "sim/cli.h"
#include "sim/scene.h"
#include "sim/series.h"
#include "sim/truth.h"

static void limb(sim_scene *sc)
{
    char err[256];
    assert_int_equal(sim_scene_builtin("limb-ulcer", sc), 0);
    sc->seed = 4;
    assert_int_equal(sim_scene_prepare(sc, err, sizeof err), 0);
}

static void test_uneven_not_exponential(void **state)
{
    (void)state;
    sim_scene base, sc;
    limb(&base);
    sim_series_model m;
    char err[256];
    assert_int_equal(sim_series_model_init(&base, 0.03, 35, 4, &m, err, sizeof err), 0);
    sim_truth t0, t;
    assert_int_equal(sim_truth_compute(&base, 2, 0, &t0), 0);
    double maxdev = 0;
    for (int i = 0; i <= 5; i++) {
        double day = 7.0 * i;
        assert_int_equal(sim_series_scene(&base, &m, day, &sc, err, sizeof err), 0);
        assert_int_equal(sim_truth_compute(&sc, 2, 0, &t), 0);
        double dev = log(t.m.area_mm2 / t0.m.area_mm2) + 0.03 * day;
        maxdev = fmax(maxdev, fabs(dev));
        if (i == 5) {
            /* calibrated so that the last visit is where exp(-K T) puts it (the limb's
             * area element moves it a little) */
            assert_near(dev, 0, 0.02);
        }
        /* the depth follows the mean radius */
        double rm = 0;
        for (int j = 0; j < 256; j++) {
            rm += sim_series_radius(&m, 2 * M_PI * j / 256, day) / 256;
        }
        assert_near(sc.profile.depth_mm / base.profile.depth_mm, rm / m.mean_r0, 1e-9);
        assert_true(t.m.max_depth_mm < t0.m.max_depth_mm + 1e-9);
    }
    /* roughly, not exactly, exponential */
    assert_true(maxdev > 0.005 && maxdev < 0.1);
    /* not a scaled copy: the ratio to the first margin varies round the edge */
    double lo = 1e9, hi = 0;
    for (int j = 0; j < 256; j++) {
        double phi = 2 * M_PI * j / 256;
        double q = sim_series_radius(&m, phi, 35) / sim_series_radius(&m, phi, 0);
        lo = fmin(lo, q);
        hi = fmax(hi, q);
    }
    assert_true(hi - lo > 0.1);
    /* the scene's 16 harmonics follow the model's margin */
    double worst = 0;
    for (int j = 0; j < 256; j++) {
        double phi = 2 * M_PI * (j + 0.5) / 256, r, dr;
        sim_margin_radius(&sc, phi, &r, &dr);
        worst = fmax(worst, fabs(r - sim_series_radius(&m, phi, 35)));
    }
    assert_true(worst < 0.1);
    /* the day's scene round-trips through JSON (woundsim.json renders it again) */
    char *js = sim_scene_to_json(&sc);
    sim_scene back;
    sim_scene_default(&back);
    assert_int_equal(sim_scene_from_json(&back, js, err, sizeof err), 0);
    free(js);
    assert_int_equal(sim_scene_prepare(&back, err, sizeof err), 0);
    sim_truth tb;
    assert_int_equal(sim_truth_compute(&back, 2, 0, &tb), 0);
    assert_near(tb.m.area_mm2, t.m.area_mm2, 1e-9 * t.m.area_mm2);
    /* healing too fast for the model is refused */
    assert_int_equal(sim_series_model_init(&base, 0.2, 100, 4, &m, err, sizeof err), -1);
}

static char g_out[1 << 14], g_err[1 << 12];

static int run(char **argv, int argc)
{
    FILE *o = fmemopen(g_out, sizeof g_out, "w"), *e = fmemopen(g_err, sizeof g_err, "w");
    int rc = woundsim_main(argc, argv, o, e);
    fclose(o);
    fclose(e);
    return rc;
}

static void test_cli(void **state)
{
    (void)state;
    char dir[] = "/tmp/test_series.XXXXXX";
    assert_non_null(mkdtemp(dir));
    char *argv[] = {"woundsim", "series", "--scene", "bowl-limb", "--visits", "2", "--interval-days",
                    "14", "--k", "0.04", "--seed", "3", "--out", dir, "--quiet", NULL};
    assert_int_equal(run(argv, 15), 0);
    char path[256];
    snprintf(path, sizeof path, "%s/series.json", dir);
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    static char text[1 << 14];
    size_t n = fread(text, 1, sizeof text - 1, f);
    text[n] = 0;
    fclose(f);
    cJSON *j = cJSON_Parse(text);
    assert_non_null(j);
    assert_near(cJSON_GetObjectItem(j, "k_per_day")->valuedouble, 0.04, 1e-12);
    cJSON *vis = cJSON_GetObjectItem(j, "visits");
    assert_int_equal(cJSON_GetArraySize(vis), 2);
    double a[2];
    for (int i = 0; i < 2; i++) {
        cJSON *v = cJSON_GetArrayItem(vis, i);
        char want[32];
        snprintf(want, sizeof want, "visit_%02d", i + 1);
        assert_string_equal(cJSON_GetObjectItem(v, "dir")->valuestring, want);
        assert_near(cJSON_GetObjectItem(v, "day")->valuedouble, 14.0 * i, 0);
        assert_string_equal(cJSON_GetObjectItem(v, "date")->valuestring, i ? "2026-01-19" : "2026-01-05");
        a[i] = cJSON_GetObjectItem(v, "area_mm2")->valuedouble;
        /* the capture it names carries the same truth and the visit's date */
        hal_capture cap;
        char cdir[300], cerr[256];
        snprintf(cdir, sizeof cdir, "%s/%s", dir, want);
        assert_int_equal(hal_capture_read(cdir, &cap, cerr, sizeof cerr), 0);
        assert_near(cap.truth.area_mm2, a[i], 1e-6 * a[i]);
        assert_non_null(strstr(cap.captured_at, cJSON_GetObjectItem(v, "date")->valuestring));
        hal_capture_free(&cap);
    }
    /* two visits: the slope is the two areas' */
    assert_near(cJSON_GetObjectItem(j, "k_fit_per_day")->valuedouble, log(a[0] / a[1]) / 14.0, 1e-12);
    assert_true(a[1] < a[0]);
    cJSON_Delete(j);
    char *bad[] = {"woundsim", "series", "--scene", "bowl-limb", "--visits", "1", "--interval-days",
                   "7", "--k", "0.03", "--seed", "1", "--out", dir, NULL};
    assert_int_equal(run(bad, 14), 2);
    assert_non_null(strstr(g_err, "--visits"));
    char *bad2[] = {"woundsim", "series", "--scene", "plane", "--visits", "3", "--interval-days",
                    "7", "--k", "0.03", "--seed", "1", "--out", dir, NULL};
    assert_int_equal(run(bad2, 14), 1);
    assert_non_null(strstr(g_err, "no wound"));
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_uneven_not_exponential),
        cmocka_unit_test(test_cli),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
