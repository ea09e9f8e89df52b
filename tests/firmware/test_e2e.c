/*
 * End to end through the simulated device: the firmware's scan (session, streaming
 * decoder, triangulation) and measurement of host-sim wounds, against the scene's truth
 * with the bounds of issue 6 (area <= 2%, volume <= 5%, max depth <= 0.2 mm, perimeter
 * <= 2%, length and width <= 0.5 mm); bad input refused with a non-zero code and one
 * line, never numbers; and the woundscan command line's exit status and JSON.
 *
 * Each capture is rendered once (level 2, seed 1) and measured several times: the scan
 * is restored from a copy before each measurement, because fw_measure fills holes in
 * place. tools/accuracy.c measures the whole suite; this is the subset CI watches.
 */
#include "testkit.h"
#include "fw/measure.h"
#include "fw/report.h"
#include "fw/scan.h"
#include "hal/backend.h"
#include "hal/capture.h"

#include <cjson/cJSON.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

/* ---- a scanned capture, kept for the group -------------------------------------------------- */

typedef struct scanned {
    const char *spec;
    bool tried, ok;
    char err[512];
    const hal_backend *backend;
    hal_device dev;
    fw_scan scan;
    pde_real *X, *Y, *Z, *sigma;  /* the scan as decoded */
    fw_measurement m;             /* the measurement with the capture's outline */
    int measure_rc;
    char measure_err[512];
} scanned;

static char g_tmp[64]; /* the command-line tests' scratch directory */

static scanned g_bowl = {.spec = "sim:bowl-plane,seed=1,noise=2"};
static scanned g_limb = {.spec = "sim:limb-ulcer,seed=1,noise=2"};
static scanned g_heel = {.spec = "sim:heel-ulcer,seed=1,noise=2"};

static size_t scan_bytes(const fw_scan *s)
{
    return (size_t)s->width * (size_t)s->height * sizeof(pde_real);
}

static void restore(scanned *c)
{
    size_t n = scan_bytes(&c->scan);
    memcpy(c->scan.X, c->X, n);
    memcpy(c->scan.Y, c->Y, n);
    memcpy(c->scan.Z, c->Z, n);
    memcpy(c->scan.sigma, c->sigma, n);
}

/* Opens, scans and measures the capture once; later calls return the kept result. */
static scanned *get(scanned *c)
{
    if (c->tried) {
        if (!c->ok) {
            fail_msg("%s: %s", c->spec, c->err);
        }
        restore(c);
        return c;
    }
    c->tried = true;
    if (hal_device_open(c->spec, &c->dev, &c->backend, c->err, sizeof c->err) != 0) {
        fail_msg("hal_device_open(%s): %s", c->spec, c->err);
    }
    fw_scan_opts so = fw_scan_defaults();
    if (fw_scan_run(&c->dev, &so, &c->scan, c->err, sizeof c->err) != 0) {
        c->backend->close(&c->dev);
        fail_msg("fw_scan_run(%s): %s", c->spec, c->err);
    }
    size_t n = scan_bytes(&c->scan);
    c->X = malloc(n);
    c->Y = malloc(n);
    c->Z = malloc(n);
    c->sigma = malloc(n);
    assert_non_null(c->X);
    assert_non_null(c->Y);
    assert_non_null(c->Z);
    assert_non_null(c->sigma);
    memcpy(c->X, c->scan.X, n);
    memcpy(c->Y, c->scan.Y, n);
    memcpy(c->Z, c->scan.Z, n);
    memcpy(c->sigma, c->scan.sigma, n);
    fw_measure_opts mo = fw_measure_defaults();
    c->measure_rc = fw_measure(&c->scan, c->dev.capture, &mo, &c->m, c->measure_err,
                               sizeof c->measure_err);
    c->ok = true;
    restore(c);
    return c;
}

static void release(scanned *c)
{
    if (c->ok) {
        fw_measurement_free(&c->m);
        fw_scan_free(&c->scan);
        free(c->X);
        free(c->Y);
        free(c->Z);
        free(c->sigma);
        c->backend->close(&c->dev);
    }
    const char *spec = c->spec;
    memset(c, 0, sizeof *c);
    c->spec = spec;
}

static int teardown_group(void **state)
{
    (void)state;
    release(&g_bowl);
    release(&g_limb);
    release(&g_heel);
    if (g_tmp[0] != '\0') {
        char cmd[160];
        snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_tmp);
        if (system(cmd) != 0) {
            return -1;
        }
    }
    return 0;
}

/* ---- accuracy bounds (issue 6; the worst-case targets) ---------------------------------------- */

enum metric { AREA, VOLUME, MAX_DEPTH, PERIMETER, LENGTH, WIDTH };

static void check_bound(scanned *c, enum metric which)
{
    get(c);
    if (c->measure_rc != 0) {
        fail_msg("%s: fw_measure refused the capture (%d): %s", c->spec, c->measure_rc, c->measure_err);
    }
    const hal_truth_metrics *t = &c->dev.capture->truth;
    const fw_metrics *m = &c->m.report.m;
    assert_true(c->dev.capture->has_truth_metrics);
    static const char *const names[] = {"area mm2", "volume mm3", "max depth mm", "perimeter mm",
                                        "length mm", "width mm"};
    const double got[] = {m->area_mm2, m->volume_mm3, m->max_depth_mm, m->perimeter_mm, m->length_mm,
                          m->width_mm};
    const double want[] = {t->area_mm2, t->volume_mm3, t->max_depth_mm, t->perimeter_mm, t->length_mm,
                           t->width_mm};
    print_message("%s: %s %.3f, true %.3f (%+.2f, %+.2f%%)\n", c->spec, names[which], got[which],
                  want[which], got[which] - want[which], 100.0 * (got[which] - want[which]) / want[which]);
    switch (which) {
    case AREA:
        assert_rel(m->area_mm2, t->area_mm2, 0.02, 1.0);
        break;
    case VOLUME:
        if (t->max_depth_mm < 1.0) {
            /* under 1 mm deep: within 0.05 mm x area */
            assert_near(m->volume_mm3, t->volume_mm3, 0.05 * t->area_mm2);
        } else {
            assert_rel(m->volume_mm3, t->volume_mm3, 0.05, 1.0);
        }
        break;
    case MAX_DEPTH:
        assert_near(m->max_depth_mm, t->max_depth_mm, 0.2);
        break;
    case PERIMETER:
        assert_rel(m->perimeter_mm, t->perimeter_mm, 0.02, 1.0);
        break;
    case LENGTH:
        assert_near(m->length_mm, t->length_mm, 0.5);
        break;
    case WIDTH:
        assert_near(m->width_mm, t->width_mm, 0.5);
        break;
    }
}

static void test_bowl_plane_area_within_2pct(void **s) { (void)s; check_bound(&g_bowl, AREA); }
static void test_bowl_plane_volume_within_5pct(void **s) { (void)s; check_bound(&g_bowl, VOLUME); }
static void test_bowl_plane_max_depth_within_0_2mm(void **s) { (void)s; check_bound(&g_bowl, MAX_DEPTH); }
/* Failed before the lid's skin ring was denoised (perimeter +8.2%: the margin lifted onto
 * the raw, noisy ring); kept at the bound. */
static void test_bowl_plane_perimeter_within_2pct(void **s) { (void)s; check_bound(&g_bowl, PERIMETER); }
static void test_bowl_plane_length_within_0_5mm(void **s) { (void)s; check_bound(&g_bowl, LENGTH); }
static void test_bowl_plane_width_within_0_5mm(void **s) { (void)s; check_bound(&g_bowl, WIDTH); }

static void test_limb_ulcer_area_within_2pct(void **s) { (void)s; check_bound(&g_limb, AREA); }
static void test_limb_ulcer_volume_within_5pct(void **s) { (void)s; check_bound(&g_limb, VOLUME); }
static void test_limb_ulcer_max_depth_within_0_2mm(void **s) { (void)s; check_bound(&g_limb, MAX_DEPTH); }
/* As above (was +8.2% on the raw ring). */
static void test_limb_ulcer_perimeter_within_2pct(void **s) { (void)s; check_bound(&g_limb, PERIMETER); }
static void test_limb_ulcer_length_within_0_5mm(void **s) { (void)s; check_bound(&g_limb, LENGTH); }
static void test_limb_ulcer_width_within_0_5mm(void **s) { (void)s; check_bound(&g_limb, WIDTH); }

/* ---- bad input: a non-zero code and one clear line, never numbers ------------------------------ */

/* fw_measure must refuse, with a one-line reason containing `expect`. */
static void expect_refusal(scanned *c, const hal_capture *meta, const fw_measure_opts *mo,
                           const char *expect)
{
    fw_measurement m;
    char err[512] = "";
    int rc = fw_measure(&c->scan, meta, mo, &m, err, sizeof err);
    double area = m.report.m.area_mm2, volume = m.report.m.volume_mm3;
    fw_measurement_free(&m);
    restore(c);
    if (rc == 0) {
        fail_msg("expected a refusal (\"%s\"), got a measurement: area %.1f mm2, volume %.1f mm3", expect,
                 area, volume);
    }
    if (strstr(err, expect) == NULL) {
        fail_msg("expected a reason containing \"%s\", got \"%s\" (code %d)", expect, err, rc);
    }
    assert_null(strchr(err, '\n'));
}

static void test_outline_that_crosses_itself_is_refused(void **s)
{
    (void)s;
    scanned *c = get(&g_bowl);
    const hal_capture *meta = c->dev.capture;
    assert_true(meta->has_aim);
    double cx = meta->aim[0], cy = meta->aim[1];
    /* a bow tie round the wound: edges 0-1 and 2-3 cross */
    double bow[8] = {cx - 150, cy - 90, cx + 150, cy + 90, cx + 150, cy - 90, cx - 150, cy + 90};
    fw_measure_opts mo = fw_measure_defaults();
    mo.outline = bow;
    mo.outline_n = 4;
    expect_refusal(c, meta, &mo, "crosses");
    /* the capture's own outline with two vertices swapped crosses too */
    int n = meta->outline_n;
    double *xy = malloc(2 * (size_t)n * sizeof *xy);
    assert_non_null(xy);
    memcpy(xy, &meta->outline[0][0], 2 * (size_t)n * sizeof *xy);
    int a = n / 8, b = n / 2 + n / 8;
    double tx = xy[2 * a], ty = xy[2 * a + 1];
    xy[2 * a] = xy[2 * b];
    xy[2 * a + 1] = xy[2 * b + 1];
    xy[2 * b] = tx;
    xy[2 * b + 1] = ty;
    mo.outline = xy;
    mo.outline_n = n;
    expect_refusal(c, meta, &mo, "crosses");
    free(xy);
}

static void test_outline_that_leaves_the_image_is_refused(void **s)
{
    (void)s;
    scanned *c = get(&g_bowl);
    const hal_capture *meta = c->dev.capture;
    int n = meta->outline_n;
    double *xy = malloc(2 * (size_t)n * sizeof *xy);
    assert_non_null(xy);
    /* the true outline moved left until part of it is beyond the image's left edge */
    double minx = 1e9;
    for (int i = 0; i < n; i++) {
        minx = meta->outline[i][0] < minx ? meta->outline[i][0] : minx;
    }
    for (int i = 0; i < n; i++) {
        xy[2 * i] = meta->outline[i][0] - minx - 40.0;
        xy[2 * i + 1] = meta->outline[i][1];
    }
    fw_measure_opts mo = fw_measure_defaults();
    mo.outline = xy;
    mo.outline_n = n;
    expect_refusal(c, meta, &mo, "leaves the image");
    free(xy);
}

/* A copy of the capture's description with another aim point (the arrays stay the
 * device's: the copy is freed with free(), not hal_capture_free). */
static hal_capture *with_aim(const hal_capture *meta, double x, double y)
{
    hal_capture *cp = malloc(sizeof *cp);
    assert_non_null(cp);
    memcpy(cp, meta, sizeof *cp);
    cp->has_aim = true;
    cp->aim[0] = x;
    cp->aim[1] = y;
    return cp;
}

static void test_auto_margin_refuses_an_aim_point_off_the_skin(void **s)
{
    (void)s;
    scanned *c = get(&g_bowl);
    /* no surface round the aim point: a 200 x 200 px patch with no points (too large a
     * hole to be filled), as where the aim falls beside the limb */
    int w = c->scan.width, x0 = 100, y0 = 100;
    for (int j = y0; j < y0 + 200; j++) {
        for (int i = x0; i < x0 + 200; i++) {
            size_t k = (size_t)j * (size_t)w + (size_t)i;
            c->scan.X[k] = c->scan.Y[k] = c->scan.Z[k] = c->scan.sigma[k] = (pde_real)NAN;
        }
    }
    hal_capture *cp = with_aim(c->dev.capture, x0 + 100, y0 + 100);
    fw_measure_opts mo = fw_measure_defaults();
    mo.auto_margin = true;
    expect_refusal(c, cp, &mo, "not on skin");
    free(cp);
}

static void test_auto_margin_refuses_an_aim_point_on_healthy_skin(void **s)
{
    (void)s;
    scanned *c = get(&g_bowl);
    /* flat skin 25 mm left of a wound 30 mm across */
    hal_capture *cp = with_aim(c->dev.capture, 180, 200);
    fw_measure_opts mo = fw_measure_defaults();
    mo.auto_margin = true;
    expect_refusal(c, cp, &mo, "no wound");
    free(cp);
}

/* The automatic margin on a heel, a dome strongly curved across the whole search window:
 * the proposal must hug the true margin (area and perimeter within 2%), not leak onto
 * the skin of the dome's flanks. */
static void test_auto_margin_on_a_heel_follows_the_true_margin(void **s)
{
    (void)s;
    scanned *c = get(&g_heel);
    fw_measure_opts mo = fw_measure_defaults();
    mo.auto_margin = true;
    fw_measurement m;
    char err[512] = "";
    int rc = fw_measure(&c->scan, c->dev.capture, &mo, &m, err, sizeof err);
    if (rc != 0) {
        fail_msg("%s: the automatic margin was refused (%d): %s", c->spec, rc, err);
    }
    const hal_truth_metrics *t = &c->dev.capture->truth;
    print_message("%s auto: area %.1f (true %.1f), perimeter %.2f (true %.2f) mm\n", c->spec,
                  m.report.m.area_mm2, t->area_mm2, m.report.m.perimeter_mm, t->perimeter_mm);
    assert_true(m.report.margin.automatic);
    double area = m.report.m.area_mm2, perim = m.report.m.perimeter_mm;
    fw_measurement_free(&m);
    assert_rel(area, t->area_mm2, 0.02, 1.0);
    assert_rel(perim, t->perimeter_mm, 0.02, 1.0);
}

static void test_no_valid_pixels_along_the_outline_is_refused(void **s)
{
    (void)s;
    scanned *c = get(&g_bowl);
    const hal_capture *meta = c->dev.capture;
    /* every pixel within 8 px of the outline's vertices and edges loses its point */
    int w = c->scan.width, h = c->scan.height, n = meta->outline_n;
    for (int v = 0; v < n; v++) {
        const double *p = meta->outline[v], *q = meta->outline[(v + 1) % n];
        for (int t = 0; t <= 16; t++) {
            double x = p[0] + (q[0] - p[0]) * t / 16.0, y = p[1] + (q[1] - p[1]) * t / 16.0;
            for (int dj = -8; dj <= 8; dj++) {
                for (int di = -8; di <= 8; di++) {
                    int i = (int)lround(x) + di, j = (int)lround(y) + dj;
                    if (i >= 0 && j >= 0 && i < w && j < h) {
                        size_t k = (size_t)j * (size_t)w + (size_t)i;
                        c->scan.X[k] = c->scan.Y[k] = c->scan.Z[k] = c->scan.sigma[k] = (pde_real)NAN;
                    }
                }
            }
        }
    }
    fw_measure_opts mo = fw_measure_defaults();
    expect_refusal(c, meta, &mo, "scan again");
}

static void test_capture_under_half_valid_is_refused(void **s)
{
    (void)s;
    /* exposure at 3% of nominal: most of the image is too dark to decode */
    const char *spec = "sim:bowl-plane,seed=1,noise=2,expo=0.03";
    hal_device dev;
    const hal_backend *be = NULL;
    char err[512] = "";
    assert_int_equal(hal_device_open(spec, &dev, &be, err, sizeof err), 0);
    fw_scan scan;
    fw_scan_opts so = fw_scan_defaults();
    int rc = fw_scan_run(&dev, &so, &scan, err, sizeof err);
    if (rc == 0) {
        double of_image = (double)scan.valid / ((double)scan.width * (double)scan.height);
        if (!(of_image < 0.5)) {
            fw_scan_free(&scan);
            be->close(&dev);
            fail_msg("%s decoded %.1f%% of the image, expected under 50%% (the test's premise)", spec,
                     100.0 * of_image);
        }
        fw_measurement m;
        fw_measure_opts mo = fw_measure_defaults();
        rc = fw_measure(&scan, dev.capture, &mo, &m, err, sizeof err);
        fw_measurement_free(&m);
        fw_scan_free(&scan);
    }
    be->close(&dev);
    assert_int_not_equal(rc, 0);
    if (strstr(err, "scan again") == NULL || strstr(err, "50%") == NULL) {
        fail_msg("expected a reason saying under 50%% decoded, scan again; got \"%s\"", err);
    }
    /* and why: the decoder's cause with its measured fraction */
    if (strstr(err, "too dark") == NULL || strstr(err, "% of the image") == NULL) {
        fail_msg("expected the reason to name darkness with its fraction; got \"%s\"", err);
    }
}

/* ---- the command line ----------------------------------------------------------------------------- */

static const char *woundscan_bin(void)
{
    const char *b = getenv("WOUNDSCAN_BIN");
    return b != NULL ? b : "build/bin/woundscan";
}

/* The scratch directory, made on first use (removed by the group teardown). */
static const char *scratch(void)
{
    if (g_tmp[0] == '\0') {
        snprintf(g_tmp, sizeof g_tmp, "/tmp/test_e2e.XXXXXX");
        assert_non_null(mkdtemp(g_tmp));
    }
    return g_tmp;
}

/* Runs woundscan with args (a shell word list); returns its exit status and what it wrote. */
static int run_cli(const char *args, char **out, char **errtext)
{
    struct stat st;
    if (stat(woundscan_bin(), &st) != 0) {
        skip(); /* built by `make all`, which `make test` runs first */
    }
    scratch();
    char cmd[2048];
    snprintf(cmd, sizeof cmd, "'%s' %s >'%s/out' 2>'%s/err' </dev/null", woundscan_bin(), args, g_tmp, g_tmp);
    int st_ = system(cmd);
    assert_true(WIFEXITED(st_));
    const char *names[2] = {"out", "err"};
    char **dst[2] = {out, errtext};
    for (int k = 0; k < 2; k++) {
        char path[128];
        snprintf(path, sizeof path, "%s/%s", g_tmp, names[k]);
        FILE *f = fopen(path, "rb");
        assert_non_null(f);
        fseek(f, 0, SEEK_END);
        long len = ftell(f);
        fseek(f, 0, SEEK_SET);
        *dst[k] = calloc((size_t)len + 1, 1);
        assert_non_null(*dst[k]);
        assert_int_equal(fread(*dst[k], 1, (size_t)len, f), (size_t)len);
        fclose(f);
    }
    return WEXITSTATUS(st_);
}

static int count_lines(const char *s)
{
    int n = 0;
    for (; *s; s++) {
        n += *s == '\n';
    }
    return n;
}

/* exit 1, exactly one line on stderr, nothing on stdout */
static void expect_cli_failure(const char *args, const char *expect)
{
    char *out, *err;
    int rc = run_cli(args, &out, &err);
    if (rc != 1 || count_lines(err) != 1 || out[0] != '\0' || strstr(err, expect) == NULL) {
        fail_msg("woundscan %s: expected status 1, one line on stderr containing \"%s\" and no output; "
                 "got status %d, stderr \"%s\", stdout \"%.200s\"",
                 args, expect, rc, err, out);
    }
    free(out);
    free(err);
}

static void expect_cli_usage(const char *args)
{
    char *out, *err;
    int rc = run_cli(args, &out, &err);
    if (rc != 2 || err[0] == '\0' || out[0] != '\0') {
        fail_msg("woundscan %s: expected status 2 with the reason on stderr; got status %d, stderr \"%s\"",
                 args, rc, err);
    }
    free(out);
    free(err);
}

static void test_cli_measure_json_is_the_report_object(void **s)
{
    (void)s;
    char *out, *err;
    int rc = run_cli("measure sim:bowl-plane,seed=1 --json", &out, &err);
    if (rc != 0) {
        fail_msg("woundscan measure --json: status %d, stderr \"%s\"", rc, err);
    }
    assert_string_equal(err, "");
    cJSON *j = cJSON_Parse(out);
    if (j == NULL) {
        fail_msg("stdout is not JSON: \"%.300s\"", out);
    }
    cJSON *fmt = cJSON_GetObjectItemCaseSensitive(j, "format");
    cJSON *ver = cJSON_GetObjectItemCaseSensitive(j, "version");
    cJSON *met = cJSON_GetObjectItemCaseSensitive(j, "metrics");
    cJSON *margin = cJSON_GetObjectItemCaseSensitive(j, "margin");
    assert_true(cJSON_IsString(fmt));
    assert_string_equal(fmt->valuestring, "woundscan-report");
    assert_true(cJSON_IsNumber(ver));
    assert_int_equal(ver->valueint, 1);
    assert_true(cJSON_IsObject(met));
    static const char *const keys[] = {"area_mm2", "projected_area_mm2", "bed_area_mm2", "volume_mm3",
                                       "raised_volume_mm3", "max_depth_mm", "mean_depth_mm",
                                       "perimeter_mm", "length_mm", "width_mm", "lxw_mm2",
                                       "ellipse_area_mm2", "kundin_volume_mm3", "mass_g"};
    for (size_t k = 0; k < sizeof keys / sizeof keys[0]; k++) {
        cJSON *v = cJSON_GetObjectItemCaseSensitive(met, keys[k]);
        if (!cJSON_IsNumber(v) || !isfinite(v->valuedouble)) {
            fail_msg("metrics.%s: expected a finite number", keys[k]);
        }
    }
    /* the bowl is 471.2 mm2: a gross error in the CLI's wiring shows here */
    assert_rel(cJSON_GetObjectItemCaseSensitive(met, "area_mm2")->valuedouble, 471.24, 0.05, 1);
    cJSON *src = cJSON_GetObjectItemCaseSensitive(margin, "source");
    assert_true(cJSON_IsString(src));
    assert_string_equal(src->valuestring, "outline");
    static const char *const blocks[] = {"sd", "model", "mass", "quality"};
    for (size_t k = 0; k < sizeof blocks / sizeof blocks[0]; k++) {
        if (!cJSON_IsObject(cJSON_GetObjectItemCaseSensitive(j, blocks[k]))) {
            fail_msg("report: expected an object \"%s\"", blocks[k]);
        }
    }
    assert_true(cJSON_IsArray(cJSON_GetObjectItemCaseSensitive(j, "not_measured")));
    cJSON_Delete(j);
    free(out);
    free(err);
}

static void test_cli_refusals_are_one_line_with_status_1(void **s)
{
    (void)s;
    /* a scene that does not exist, a capture directory that does not exist */
    expect_cli_failure("measure sim:no-such-scene", "no-such-scene");
    expect_cli_failure("measure /nonexistent/capture --json", "/nonexistent/capture");
    /* an outline file that is not a JSON array of points */
    char path[128];
    snprintf(path, sizeof path, "%s/bad.json", scratch());
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs("{\"not\": \"an array\"}", f);
    fclose(f);
    char args[256];
    snprintf(args, sizeof args, "measure sim:bowl-plane --outline '%s'", path);
    expect_cli_failure(args, "bad.json");
}

static void test_cli_self_crossing_outline_gives_status_1_and_no_numbers(void **s)
{
    (void)s;
    char path[128];
    snprintf(path, sizeof path, "%s/bowtie.json", scratch());
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs("[[490, 310], [790, 490], [790, 310], [490, 490]]", f);
    fclose(f);
    char args[256];
    snprintf(args, sizeof args, "measure sim:bowl-plane --json --outline '%s'", path);
    expect_cli_failure(args, "crosses");
}

static void test_cli_underexposed_capture_gives_status_1_scan_again(void **s)
{
    (void)s;
    expect_cli_failure("measure sim:bowl-plane,expo=0.03", "scan again");
}

static void test_cli_usage_errors_give_status_2(void **s)
{
    (void)s;
    expect_cli_usage("");
    expect_cli_usage("frobnicate");
    expect_cli_usage("measure");
    expect_cli_usage("measure sim:bowl-plane --no-such-option");
    expect_cli_usage("depth sim:bowl-plane");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bowl_plane_area_within_2pct),
        cmocka_unit_test(test_bowl_plane_volume_within_5pct),
        cmocka_unit_test(test_bowl_plane_max_depth_within_0_2mm),
        cmocka_unit_test(test_bowl_plane_perimeter_within_2pct),
        cmocka_unit_test(test_bowl_plane_length_within_0_5mm),
        cmocka_unit_test(test_bowl_plane_width_within_0_5mm),
        cmocka_unit_test(test_limb_ulcer_area_within_2pct),
        cmocka_unit_test(test_limb_ulcer_volume_within_5pct),
        cmocka_unit_test(test_limb_ulcer_max_depth_within_0_2mm),
        cmocka_unit_test(test_limb_ulcer_perimeter_within_2pct),
        cmocka_unit_test(test_limb_ulcer_length_within_0_5mm),
        cmocka_unit_test(test_limb_ulcer_width_within_0_5mm),
        cmocka_unit_test(test_outline_that_crosses_itself_is_refused),
        cmocka_unit_test(test_outline_that_leaves_the_image_is_refused),
        cmocka_unit_test(test_auto_margin_refuses_an_aim_point_off_the_skin),
        cmocka_unit_test(test_auto_margin_refuses_an_aim_point_on_healthy_skin),
        cmocka_unit_test(test_auto_margin_on_a_heel_follows_the_true_margin),
        cmocka_unit_test(test_no_valid_pixels_along_the_outline_is_refused),
        cmocka_unit_test(test_capture_under_half_valid_is_refused),
        cmocka_unit_test(test_cli_measure_json_is_the_report_object),
        cmocka_unit_test(test_cli_refusals_are_one_line_with_status_1),
        cmocka_unit_test(test_cli_self_crossing_outline_gives_status_1_and_no_numbers),
        cmocka_unit_test(test_cli_underexposed_capture_gives_status_1_scan_again),
        cmocka_unit_test(test_cli_usage_errors_give_status_2),
    };
    return cmocka_run_group_tests(tests, NULL, teardown_group);
}
