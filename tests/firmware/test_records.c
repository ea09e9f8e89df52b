/*
 * The nurse's round end to end: `woundsim series` renders a 6-visit weekly limb-ulcer
 * series healing at k = 0.03/day; `woundscan visit` stores each capture; `woundscan
 * history` and `export` read them back. Checked against the series' truth (the issue's
 * targets): every visit's area within 2% and volume within 5%; PAR at 4 weeks within 2
 * percentage points of the true one; k within 10% of k_fit_per_day with a 95% interval
 * no wider than ±25% of k that holds k_fit_per_day. The history JSON has the documented
 * keys; the FHIR Bundle validates against the R4 schema (../shared/fhir/validate.py
 * from the repository root; skipped, saying so, where it is absent) and carries the
 * history's values within rounding; the pictures are written and carry text, legend
 * and chart. Bad input (unknown patient, new wound without aetiology, future date,
 * damaged or locked store) exits non-zero with one line and leaves the store as it was.
 * The shape forecast (issue 16): from visits 1-5, visit 6's area within 10% and inside
 * the band, the volume within 25%, drawn on the picture; a visit without a record left
 * out; two visits and a date before the latest visit refused.
 */
#include "testkit.h"
#include "fw/store.h"

#include <cjson/cJSON.h>
#include <png.h>
#include <sqlite3.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "sim/cli.h"

#define NVISITS 6

static char g_dir[64];
static char g_db[128];
static cJSON *g_series;      /* series.json */
static cJSON *g_visit_json[NVISITS];

static const char *bin(void)
{
    const char *b = getenv("WOUNDSCAN_BIN");
    return b != NULL ? b : "build/bin/woundscan";
}

/* woundscan ARGS: exit status; stdout into *out (malloc'ed), stderr's first line into err */
static int woundscan(const char *args, char **out, char *err, size_t errlen)
{
    char cmd[4096], errpath[128];
    snprintf(errpath, sizeof errpath, "%s/stderr.txt", g_dir);
    snprintf(cmd, sizeof cmd, "'%s' %s 2>'%s' </dev/null", bin(), args, errpath);
    FILE *p = popen(cmd, "r");
    assert_non_null(p);
    size_t cap = 1 << 16, len = 0;
    char *buf = malloc(cap);
    size_t got;
    while ((got = fread(buf + len, 1, cap - len - 1, p)) > 0) {
        len += got;
        if (len + 1 >= cap) {
            cap *= 2;
            buf = realloc(buf, cap);
        }
    }
    buf[len] = '\0';
    int st = pclose(p);
    FILE *e = fopen(errpath, "r");
    err[0] = '\0';
    if (e != NULL) {
        if (fgets(err, (int)errlen, e) == NULL) {
            err[0] = '\0';
        }
        char more[8];
        if (fgets(more, sizeof more, e) != NULL && strstr(err, "time:") == NULL) {
            fail_msg("stderr has more than one line after '%s'", err);
        }
        fclose(e);
    }
    if (out != NULL) {
        *out = buf;
    } else {
        free(buf);
    }
    assert_true(WIFEXITED(st));
    return WEXITSTATUS(st);
}

static double num(const cJSON *o, const char *k)
{
    const cJSON *it = cJSON_GetObjectItemCaseSensitive(o, k);
    if (!cJSON_IsNumber(it)) {
        fail_msg("key '%s': not a number", k);
    }
    return it->valuedouble;
}

static cJSON *history(const char *extra)
{
    char args[512], err[512], *out;
    snprintf(args, sizeof args, "history --db '%s' --patient P-0001 --json %s", g_db, extra);
    assert_int_equal(woundscan(args, &out, err, sizeof err), 0);
    cJSON *j = cJSON_Parse(out);
    free(out);
    assert_non_null(j);
    return j;
}

/* the store's content as one string (visits and wounds), to show nothing changed */
static char *store_state(void)
{
    sqlite3 *db;
    sqlite3_stmt *q;
    assert_int_equal(sqlite3_open_v2(g_db, &db, SQLITE_OPEN_READONLY, NULL), SQLITE_OK);
    assert_int_equal(sqlite3_prepare_v2(db,
                                        "SELECT (SELECT count(*) FROM visits) || '/' || (SELECT count(*) FROM"
                                        " wounds) || '/' || (SELECT count(*) FROM patients) || '/' ||"
                                        " (SELECT coalesce(sum(area_mm2), 0) FROM visits)",
                                        -1, &q, NULL),
                     SQLITE_OK);
    assert_int_equal(sqlite3_step(q), SQLITE_ROW);
    char *s = strdup((const char *)sqlite3_column_text(q, 0));
    sqlite3_finalize(q);
    sqlite3_close(db);
    return s;
}

static int setup(void **state)
{
    (void)state;
    struct stat st;
    if (stat(bin(), &st) != 0) {
        fprintf(stderr, "test_records: %s is not built (make all)\n", bin());
        return -1;
    }
    snprintf(g_dir, sizeof g_dir, "/tmp/test_records.XXXXXX");
    if (mkdtemp(g_dir) == NULL) {
        return -1;
    }
    snprintf(g_db, sizeof g_db, "%s/records.db", g_dir);
    char out[300];
    snprintf(out, sizeof out, "%s/series", g_dir);
    char *argv[] = {"woundsim", "series", "--scene", "limb-ulcer", "--visits", "6", "--interval-days",
                    "7", "--k", "0.03", "--seed", "1", "--out", out, "--quiet", NULL};
    if (woundsim_main(15, argv, stdout, stderr) != 0) {
        return -1;
    }
    char path[400];
    snprintf(path, sizeof path, "%s/series.json", out);
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        return -1;
    }
    static char text[1 << 15];
    size_t n = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[n] = '\0';
    g_series = cJSON_Parse(text);
    return g_series != NULL ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    cJSON_Delete(g_series);
    for (int i = 0; i < NVISITS; i++) {
        cJSON_Delete(g_visit_json[i]);
    }
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
    return system(cmd) == 0 ? 0 : -1;
}

/* ---- the round and its targets ------------------------------------------------------------- */

static void test_visits_within_single_capture_targets(void **state)
{
    (void)state;
    cJSON *vis = cJSON_GetObjectItem(g_series, "visits");
    assert_int_equal(cJSON_GetArraySize(vis), NVISITS);
    for (int i = 0; i < NVISITS; i++) {
        const cJSON *t = cJSON_GetArrayItem(vis, i);
        char args[1024], err[512], *out;
        /* the first visit names the wound; later ones need not */
        snprintf(args, sizeof args, "visit '%s/series/%s' --db '%s' --patient P-0001 --wound W1 %s --json",
                 g_dir, cJSON_GetObjectItem(t, "dir")->valuestring, g_db,
                 i == 0 ? "--aetiology venous --site 'left medial malleolus' --snomed 719466008" : "");
        int rc = woundscan(args, &out, err, sizeof err);
        if (rc != 0) {
            fail_msg("visit %d: exit %d: %s", i + 1, rc, err);
        }
        cJSON *j = cJSON_Parse(out);
        free(out);
        assert_non_null(j);
        g_visit_json[i] = j;
        const cJSON *m = cJSON_GetObjectItem(cJSON_GetObjectItem(j, "report"), "metrics");
        double a = num(m, "area_mm2"), v = num(m, "volume_mm3");
        double ta = num(t, "area_mm2"), tv = num(t, "volume_mm3");
        print_message("visit %d day %2.0f: area %.1f (truth %.1f, %+.2f%%), volume %.1f (truth %.1f, %+.2f%%)\n",
                      i + 1, num(t, "day"), a, ta, 100 * (a / ta - 1), v, tv, 100 * (v / tv - 1));
        assert_rel(a, ta, 0.02, 0);
        assert_rel(v, tv, 0.05, 0);
        /* the visit's date is the capture's */
        const char *at = cJSON_GetObjectItem(cJSON_GetObjectItem(j, "visit"), "taken_at")->valuestring;
        assert_memory_equal(at, cJSON_GetObjectItem(t, "date")->valuestring, 10);
        /* the trend since the last visit comes with it */
        const cJSON *tr = cJSON_GetObjectItem(j, "trend");
        assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(tr, "visits")), i + 1);
    }
}

static void test_healing_targets(void **state)
{
    (void)state;
    cJSON *h = history("");
    const cJSON *w = cJSON_GetArrayItem(cJSON_GetObjectItem(h, "wounds"), 0);
    cJSON *vis = cJSON_GetObjectItem(g_series, "visits");
    double a0 = num(cJSON_GetArrayItem(vis, 0), "area_mm2"), a28 = NAN;
    for (int i = 0; i < NVISITS; i++) {
        if (num(cJSON_GetArrayItem(vis, i), "day") == 28) {
            a28 = num(cJSON_GetArrayItem(vis, i), "area_mm2");
        }
    }
    double par4_true = 100 * (1 - a28 / a0), par4 = num(w, "par_4wk_percent");
    double kfit = num(g_series, "k_fit_per_day"), k = num(w, "k_per_day");
    const cJSON *ci = cJSON_GetObjectItem(w, "k_ci");
    double lo = cJSON_GetArrayItem(ci, 0)->valuedouble, hi = cJSON_GetArrayItem(ci, 1)->valuedouble;
    print_message("PAR at 4 weeks %.2f%% (truth %.2f%%); k %.5f/day (k_fit %.5f, %+.1f%%), 95%% "
                  "[%.5f, %.5f] = -%.1f%% / +%.1f%% of k\n",
                  par4, par4_true, k, kfit, 100 * (k / kfit - 1), lo, hi, 100 * (k - lo) / k,
                  100 * (hi - k) / k);
    assert_near(par4, par4_true, 2.0);
    assert_rel(k, kfit, 0.10, 0);
    assert_true(lo <= kfit && kfit <= hi);
    assert_true(k - lo <= 0.25 * k && hi - k <= 0.25 * k);
    /* venous: 40% by week 3 (the wound is on track) */
    assert_true(cJSON_IsTrue(cJSON_GetObjectItem(w, "on_track")));
    cJSON_Delete(h);
}

static unsigned char *read_png(const char *path, int *w, int *h);
static int count_near(const unsigned char *p, int w, int x0, int y0, int x1, int y1, int r, int g, int b,
                      int tol);

/* The first n visits of the round copied into a store of their own (no measuring again);
 * visit `bare` (-1: none) without its record, as a ruler visit typed in would be */
static void copy_visits(const char *dst, int n, int bare)
{
    char err[512];
    fw_store *a = NULL, *b = NULL;
    assert_int_equal(fw_store_open(g_db, NULL, &a, err, sizeof err), 0);
    unlink(dst);
    assert_int_equal(fw_store_open(dst, NULL, &b, err, sizeof err), 0);
    fw_wound w;
    assert_int_equal(fw_store_wound(a, "P-0001", "W1", &w, err, sizeof err), 0);
    fw_visit *v = NULL;
    int nv = 0;
    assert_int_equal(fw_store_visits(a, "P-0001", "W1", &v, &nv, err, sizeof err), 0);
    assert_true(nv >= n);
    for (int i = 0; i < n; i++) {
        if (i == bare) {
            v[i].record_bytes = 0;
        }
        assert_int_equal(fw_store_add_visit(b, &v[i], &w, NULL, err, sizeof err), 0);
    }
    free(v);
    fw_store_close(a);
    fw_store_close(b);
}

/* `woundscan history --json --forecast DATE` of the store db: the parsed output (the
 * caller frees it) and, in *f, the first wound's forecast object */
/* the forecast left exactly one visit out, for this reason */
static void assert_left_out(const cJSON *f, const char *reason)
{
    const cJSON *lo = cJSON_GetObjectItem(f, "visits_left_out");
    assert_int_equal(cJSON_GetArraySize(lo), 1);
    const cJSON *r = cJSON_GetObjectItem(cJSON_GetArrayItem(lo, 0), "reason");
    assert_true(cJSON_IsString(r));
    assert_string_equal(r->valuestring, reason);
}

static cJSON *forecast_json(const char *db, const char *date, const cJSON **f)
{
    char args[1024], err[512], *out;
    snprintf(args, sizeof args, "history --db '%s' --patient P-0001 --json --forecast %s", db, date);
    assert_int_equal(woundscan(args, &out, err, sizeof err), 0);
    cJSON *h = cJSON_Parse(out);
    free(out);
    assert_non_null(h);
    *f = cJSON_GetObjectItem(cJSON_GetArrayItem(cJSON_GetObjectItem(h, "wounds"), 0), "forecast");
    return h;
}

/* The shape forecast one visit ahead (issue 16): from visits 1..5 at visit 6's date, the
 * area within 10% of visit 6's truth, and its band holding it; the volume within 25%;
 * the picture draws it; two visits are refused, saying three are needed. */
static void test_forecast_one_visit_ahead(void **state)
{
    (void)state;
    char db[160], args[1024], err[512], *out;
    snprintf(db, sizeof db, "%s/five.db", g_dir);
    copy_visits(db, NVISITS - 1, -1);
    const cJSON *t6 = cJSON_GetArrayItem(cJSON_GetObjectItem(g_series, "visits"), NVISITS - 1);
    snprintf(args, sizeof args, "history --db '%s' --patient P-0001 --json --forecast %s --png '%s/fc.png'",
             db, cJSON_GetObjectItem(t6, "date")->valuestring, g_dir);
    int rc = woundscan(args, &out, err, sizeof err);
    if (rc != 0) {
        fail_msg("history --forecast: exit %d: %s", rc, err);
    }
    cJSON *h = cJSON_Parse(out);
    free(out);
    assert_non_null(h);
    const cJSON *f = cJSON_GetObjectItem(cJSON_GetArrayItem(cJSON_GetObjectItem(h, "wounds"), 0), "forecast");
    assert_non_null(f);
    double a = num(f, "area_mm2"), ta = num(t6, "area_mm2"), ae = num(f, "exponential_area_mm2");
    double v = num(f, "volume_mm3"), tv = num(t6, "volume_mm3");
    const cJSON *band = cJSON_GetObjectItem(f, "area_band_mm2");
    double lo = cJSON_GetArrayItem(band, 0)->valuedouble, hi = cJSON_GetArrayItem(band, 1)->valuedouble;
    print_message("forecast at visit 6: area %.1f (truth %.1f, %+.2f%%; 95%% %.1f..%.1f), exponential "
                  "%.1f (%+.2f%%); volume %.1f (truth %.1f, %+.2f%%)\n",
                  a, ta, 100 * (a / ta - 1), lo, hi, ae, 100 * (ae / ta - 1), v, tv, 100 * (v / tv - 1));
    assert_rel(a, ta, 0.10, 0);
    assert_true(lo <= ta && ta <= hi);
    assert_rel(v, tv, 0.25, 0);
    assert_int_equal((int)num(f, "visits_used"), NVISITS - 1);
    assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(cJSON_GetObjectItem(f, "margin"), "radius_mm")), 64);
    cJSON_Delete(h);
    char png[160];
    struct stat st;
    snprintf(png, sizeof png, "%s/fc.png", g_dir);
    assert_int_equal(stat(png, &st), 0);
    /* the dashed magenta margin on the overlay, the forecast's point on the chart */
    int pw, ph;
    unsigned char *pix = read_png(png, &pw, &ph);
    int on_overlay = count_near(pix, pw, 24, 160, 584, 720, 230, 0, 200, 40);
    int on_chart = count_near(pix, pw, 700, 180, 1380, 640, 230, 0, 200, 40);
    free(pix);
    print_message("forecast picture: %d magenta pixels on the overlay, %d on the chart\n", on_overlay,
                  on_chart);
    assert_true(on_overlay > 150);
    assert_true(on_chart > 30);
    /* text: the forecast's lines */
    snprintf(args, sizeof args, "history --db '%s' --patient P-0001 --forecast %s", db,
             cJSON_GetObjectItem(t6, "date")->valuestring);
    assert_int_equal(woundscan(args, &out, err, sizeof err), 0);
    assert_non_null(strstr(out, "forecast "));
    free(out);
    /* a visit without its record is left out of the forecast, not of the trend */
    copy_visits(db, NVISITS - 1, 1);
    h = forecast_json(db, cJSON_GetObjectItem(t6, "date")->valuestring, &f);
    assert_int_equal((int)num(f, "visits_used"), NVISITS - 2);
    assert_rel(num(f, "area_mm2"), ta, 0.10, 0);
    assert_left_out(f, "no record");
    cJSON_Delete(h);
    /* a manual visit (a PDE template, not scanned) on visit 6's date is left out of the
     * forecast too: its margin is an ellipse from a ruler, not an observation */
    copy_visits(db, NVISITS - 1, -1);
    snprintf(args, sizeof args,
             "visit --manual 24,17,4 --db '%s' --patient P-0001 --wound W1 --date %s", db,
             cJSON_GetObjectItem(t6, "date")->valuestring);
    assert_int_equal(woundscan(args, &out, err, sizeof err), 0);
    free(out);
    h = forecast_json(db, cJSON_GetObjectItem(t6, "date")->valuestring, &f);
    assert_int_equal((int)num(f, "visits_used"), NVISITS - 1);
    /* left out because it is manual, not because its margin failed some other check */
    assert_left_out(f, "manual");
    cJSON_Delete(h);
    /* two visits: refused, one line naming the three needed; a date before the latest visit */
    copy_visits(db, 2, -1);
    snprintf(args, sizeof args, "history --db '%s' --patient P-0001 --forecast %s", db,
             cJSON_GetObjectItem(t6, "date")->valuestring);
    assert_int_equal(woundscan(args, &out, err, sizeof err), 1);
    free(out);
    assert_non_null(strstr(err, "needs 3 visits"));
    copy_visits(db, NVISITS - 1, -1);
    snprintf(args, sizeof args, "history --db '%s' --patient P-0001 --forecast 2025-01-01", db);
    assert_int_equal(woundscan(args, &out, err, sizeof err), 1);
    free(out);
    assert_non_null(strstr(err, "before the latest visit"));
    snprintf(args, sizeof args, "history --db '%s' --patient P-0001 --forecast tomorrow", db);
    assert_int_equal(woundscan(args, &out, err, sizeof err), 2);
    free(out);
}

static void test_history_json_keys(void **state)
{
    (void)state;
    cJSON *h = history("--wound W1");
    assert_string_equal(cJSON_GetObjectItem(h, "format")->valuestring, "woundscan-history");
    assert_int_equal((int)num(h, "version"), 1);
    assert_string_equal(cJSON_GetObjectItem(h, "patient")->valuestring, "P-0001");
    const cJSON *w = cJSON_GetArrayItem(cJSON_GetObjectItem(h, "wounds"), 0);
    assert_string_equal(cJSON_GetObjectItem(w, "wound")->valuestring, "W1");
    assert_string_equal(cJSON_GetObjectItem(w, "aetiology")->valuestring, "venous");
    const cJSON *vis = cJSON_GetObjectItem(w, "visits");
    assert_int_equal(cJSON_GetArraySize(vis), NVISITS);
    static const char *const vkeys[] = {"day", "area_mm2", "volume_mm3", "max_depth_mm", "perimeter_mm"};
    for (int i = 0; i < NVISITS; i++) {
        const cJSON *v = cJSON_GetArrayItem(vis, i);
        assert_true(cJSON_IsString(cJSON_GetObjectItem(v, "date")));
        for (int k = 0; k < 5; k++) {
            num(v, vkeys[k]);
        }
        assert_near(num(v, "day"), 7.0 * i, 0);
        /* the stored values are the visit's report */
        const cJSON *m = cJSON_GetObjectItem(cJSON_GetObjectItem(g_visit_json[i], "report"), "metrics");
        assert_near(num(v, "area_mm2"), num(m, "area_mm2"), 1e-9);
        assert_near(num(v, "max_depth_mm"), num(m, "max_depth_mm"), 1e-9);
    }
    num(w, "par_percent");
    num(w, "par_4wk_percent");
    num(w, "gilman_mm_per_day");
    num(w, "k_per_day");
    assert_true(cJSON_IsBool(cJSON_GetObjectItem(w, "on_track")));
    assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(w, "k_ci")), 2);
    const cJSON *pc = cJSON_GetObjectItem(w, "predicted_closure");
    assert_true(cJSON_IsString(pc) && strlen(pc->valuestring) == 10);
    /* PAR is the first and last visits' */
    double a0 = num(cJSON_GetArrayItem(vis, 0), "area_mm2"), a5 = num(cJSON_GetArrayItem(vis, 5), "area_mm2");
    assert_near(num(w, "par_percent"), 100 * (1 - a5 / a0), 1e-9);
    cJSON_Delete(h);
    /* no wound of that id */
    char args[512], err[512];
    snprintf(args, sizeof args, "history --db '%s' --patient P-0001 --wound W7 --json", g_db);
    assert_int_equal(woundscan(args, NULL, err, sizeof err), 1);
    assert_non_null(strstr(err, "no wound 'W7'"));
}

/* the Observation components of a visit, by code */
static double component(const cJSON *obs, const char *code, const char *unit)
{
    const cJSON *c;
    cJSON_ArrayForEach(c, cJSON_GetObjectItem(obs, "component"))
    {
        const cJSON *cd = cJSON_GetArrayItem(cJSON_GetObjectItem(cJSON_GetObjectItem(c, "code"), "coding"), 0);
        if (strcmp(cJSON_GetObjectItem(cd, "code")->valuestring, code) == 0) {
            const cJSON *q = cJSON_GetObjectItem(c, "valueQuantity");
            assert_string_equal(cJSON_GetObjectItem(q, "code")->valuestring, unit);
            assert_string_equal(cJSON_GetObjectItem(q, "system")->valuestring, "http://unitsofmeasure.org");
            return num(q, "value");
        }
    }
    fail_msg("no component %s", code);
    return NAN;
}

static int validate(const char *path)
{
    char cmd[600];
    snprintf(cmd, sizeof cmd, "python3 ../shared/fhir/validate.py '%s' >/dev/null 2>&1", path);
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static void test_fhir_export(void **state)
{
    (void)state;
    char path[200], args[512], err[512];
    snprintf(path, sizeof path, "%s/bundle.json", g_dir);
    snprintf(args, sizeof args, "export --db '%s' --patient P-0001 --fhir '%s'", g_db, path);
    assert_int_equal(woundscan(args, NULL, err, sizeof err), 0);
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    static char text[1 << 17];
    size_t n = fread(text, 1, sizeof text - 1, f);
    text[n] = '\0';
    fclose(f);
    cJSON *b = cJSON_Parse(text);
    assert_non_null(b);
    assert_string_equal(cJSON_GetObjectItem(b, "type")->valuestring, "collection");
    cJSON *h = history("");
    const cJSON *hv = cJSON_GetObjectItem(cJSON_GetArrayItem(cJSON_GetObjectItem(h, "wounds"), 0), "visits");
    int nobs = 0, npat = 0, ncond = 0, ndev = 0;
    const cJSON *e;
    cJSON_ArrayForEach(e, cJSON_GetObjectItem(b, "entry"))
    {
        const cJSON *r = cJSON_GetObjectItem(e, "resource");
        const char *type = cJSON_GetObjectItem(r, "resourceType")->valuestring;
        if (strcmp(type, "Patient") == 0) {
            npat++;
            /* the pseudonym only: an identifier, no name, birth date or address */
            assert_null(cJSON_GetObjectItem(r, "name"));
            assert_null(cJSON_GetObjectItem(r, "birthDate"));
            assert_string_equal(cJSON_GetObjectItem(cJSON_GetArrayItem(cJSON_GetObjectItem(r, "identifier"), 0),
                                                    "value")->valuestring, "P-0001");
        } else if (strcmp(type, "Condition") == 0) {
            ncond++;
            const cJSON *site = cJSON_GetArrayItem(cJSON_GetObjectItem(r, "bodySite"), 0);
            assert_string_equal(cJSON_GetObjectItem(site, "text")->valuestring, "left medial malleolus");
        } else if (strcmp(type, "Device") == 0) {
            ndev++;
            assert_string_equal(cJSON_GetObjectItem(cJSON_GetArrayItem(cJSON_GetObjectItem(r, "deviceName"), 0),
                                                    "name")->valuestring, "WoundScan");
        } else if (strcmp(type, "Observation") == 0) {
            const cJSON *code = cJSON_GetArrayItem(cJSON_GetObjectItem(cJSON_GetObjectItem(r, "code"), "coding"), 0);
            assert_string_equal(cJSON_GetObjectItem(code, "code")->valuestring, "72287-6");
            const cJSON *v = cJSON_GetArrayItem(hv, nobs);
            assert_non_null(v);
            /* the history's values within the export's rounding (0.001 of the unit) */
            assert_near(component(r, "89260-4", "cm2"), num(v, "area_mm2") / 100, 0.0005 + 1e-12);
            assert_near(component(r, "woundvolume", "mL"), num(v, "volume_mm3") / 1000, 0.0005 + 1e-12);
            assert_near(component(r, "39127-6", "cm"), num(v, "max_depth_mm") / 10, 0.0005 + 1e-12);
            assert_near(component(r, "39126-8", "cm"), num(v, "length_mm") / 10, 0.0005 + 1e-12);
            assert_near(component(r, "39125-0", "cm"), num(v, "width_mm") / 10, 0.0005 + 1e-12);
            nobs++;
        }
    }
    assert_int_equal(npat, 1);
    assert_int_equal(ncond, 1);
    assert_int_equal(ndev, 1);
    assert_int_equal(nobs, NVISITS);
    cJSON_Delete(h);
    struct stat st;
    if (stat("../shared/fhir/validate.py", &st) != 0) {
        print_message("FHIR schema check SKIPPED: ../shared/fhir/validate.py (the R4 JSON schema, "
                      "from the repository root) is absent here\n");
        cJSON_Delete(b);
        skip();
    }
    assert_int_equal(validate(path), 0);
    /* and the check can fail: an Observation with a status FHIR does not know */
    cJSON_ArrayForEach(e, cJSON_GetObjectItem(b, "entry"))
    {
        cJSON *r = cJSON_GetObjectItem(e, "resource");
        if (strcmp(cJSON_GetObjectItem(r, "resourceType")->valuestring, "Observation") == 0) {
            cJSON_ReplaceItemInObject(r, "status", cJSON_CreateString("done-ish"));
            break;
        }
    }
    char *bad = cJSON_Print(b);
    cJSON_Delete(b);
    snprintf(path, sizeof path, "%s/bad-bundle.json", g_dir);
    f = fopen(path, "w");
    fputs(bad, f);
    fclose(f);
    free(bad);
    assert_int_equal(validate(path), 1);
}

/* ---- the pictures -------------------------------------------------------------------------- */

static unsigned char *read_png(const char *path, int *w, int *h)
{
    png_image im;
    memset(&im, 0, sizeof im);
    im.version = PNG_IMAGE_VERSION;
    assert_true(png_image_begin_read_from_file(&im, path));
    im.format = PNG_FORMAT_RGB;
    unsigned char *buf = malloc(PNG_IMAGE_SIZE(im));
    assert_true(png_image_finish_read(&im, NULL, buf, 0, NULL));
    *w = (int)im.width;
    *h = (int)im.height;
    return buf;
}

/* pixels in the box that are near c */
static int count_near(const unsigned char *p, int w, int x0, int y0, int x1, int y1, int r, int g, int b,
                      int tol)
{
    int n = 0;
    for (int y = y0; y < y1; y++) {
        for (int x = x0; x < x1; x++) {
            const unsigned char *q = p + 3 * ((size_t)y * (size_t)w + (size_t)x);
            n += abs(q[0] - r) <= tol && abs(q[1] - g) <= tol && abs(q[2] - b) <= tol;
        }
    }
    return n;
}

static void test_pictures(void **state)
{
    (void)state;
    char path[200], args[600], err[512];
    snprintf(path, sizeof path, "%s/history.png", g_dir);
    snprintf(args, sizeof args, "history --db '%s' --patient P-0001 --png '%s'", g_db, path);
    char *out;
    assert_int_equal(woundscan(args, &out, err, sizeof err), 0);
    assert_non_null(strstr(out, "healing rate k"));
    free(out);
    int w, h;
    unsigned char *p = read_png(path, &w, &h);
    assert_int_equal(w, 1400);
    assert_int_equal(h, 780);
    /* the title's dark text on white, the chart's fitted curve (blue), the overlay's
     * margin (yellow) and the 4-week mark (green: on track) */
    assert_true(count_near(p, w, 20, 10, 900, 50, 20, 20, 20, 40) > 500);
    assert_true(count_near(p, w, 700, 180, 1380, 640, 30, 90, 200, 30) > 300);
    assert_true(count_near(p, w, 24, 160, 584, 720, 255, 230, 0, 40) > 300);
    assert_true(count_near(p, w, 700, 180, 1380, 640, 20, 150, 60, 30) > 100);
    free(p);
    /* the measurement's own picture: depth legend (its ramp's blue end) and scale bar */
    snprintf(path, sizeof path, "%s/overlay.png", g_dir);
    snprintf(args, sizeof args, "measure '%s/series/visit_01' --png '%s'", g_dir, path);
    assert_int_equal(woundscan(args, NULL, err, sizeof err), 0);
    p = read_png(path, &w, &h);
    assert_true(count_near(p, w, w - 120, 40, w, 60 + h / 3, 0, 0, 255, 20) > 40);
    assert_true(count_near(p, w, 0, h - 60, 200, h, 20, 20, 20, 30) > 300);
    free(p);
}

/* ---- refusals ------------------------------------------------------------------------------ */

static void test_bad_input(void **state)
{
    (void)state;
    char args[1024], err[512], *before = store_state();
    const char *cap = "series/visit_03";
    /* a new wound without its aetiology */
    snprintf(args, sizeof args, "visit '%s/%s' --db '%s' --patient P-0001 --wound W2", g_dir, cap, g_db);
    assert_int_equal(woundscan(args, NULL, err, sizeof err), 1);
    assert_non_null(strstr(err, "--aetiology"));
    /* a future date */
    snprintf(args, sizeof args, "visit '%s/%s' --db '%s' --patient P-0001 --wound W1 --date 2999-01-01",
             g_dir, cap, g_db);
    assert_int_equal(woundscan(args, NULL, err, sizeof err), 1);
    assert_non_null(strstr(err, "future"));
    /* not a date */
    snprintf(args, sizeof args, "visit '%s/%s' --db '%s' --patient P-0001 --wound W1 --date 2026-02-30",
             g_dir, cap, g_db);
    assert_int_equal(woundscan(args, NULL, err, sizeof err), 2);
    /* another aetiology for the same wound */
    snprintf(args, sizeof args, "visit '%s/%s' --db '%s' --patient P-0001 --wound W1 --aetiology pressure",
             g_dir, cap, g_db);
    assert_int_equal(woundscan(args, NULL, err, sizeof err), 1);
    assert_non_null(strstr(err, "recorded as venous"));
    /* a locked store */
    sqlite3 *db;
    assert_int_equal(sqlite3_open(g_db, &db), SQLITE_OK);
    assert_int_equal(sqlite3_exec(db, "BEGIN EXCLUSIVE", NULL, NULL, NULL), SQLITE_OK);
    snprintf(args, sizeof args, "visit '%s/%s' --db '%s' --patient P-0001 --wound W1", g_dir, cap, g_db);
    assert_int_equal(woundscan(args, NULL, err, sizeof err), 1);
    assert_non_null(strstr(err, "locked"));
    sqlite3_exec(db, "ROLLBACK", NULL, NULL, NULL);
    sqlite3_close(db);
    char *after = store_state();
    assert_string_equal(before, after);
    free(after);
    /* unknown patient; usage */
    snprintf(args, sizeof args, "history --db '%s' --patient P-9999", g_db);
    assert_int_equal(woundscan(args, NULL, err, sizeof err), 1);
    assert_non_null(strstr(err, "unknown patient 'P-9999'"));
    snprintf(args, sizeof args, "export --db '%s' --patient P-0001", g_db);
    assert_int_equal(woundscan(args, NULL, err, sizeof err), 2);
    /* a damaged store */
    char bad[200];
    snprintf(bad, sizeof bad, "%s/damaged.db", g_dir);
    FILE *f = fopen(bad, "w");
    fputs("this is not a record store, it is a shopping list\n", f);
    fclose(f);
    snprintf(args, sizeof args, "visit '%s/%s' --db '%s' --patient P-0001 --wound W1", g_dir, cap, bad);
    assert_int_equal(woundscan(args, NULL, err, sizeof err), 1);
    assert_non_null(strstr(err, "not a WoundScan store"));
    after = store_state();
    assert_string_equal(before, after);
    free(after);
    free(before);
}

static void test_out_of_order(void **state)
{
    (void)state;
    /* an older visit typed in later: the trend sorts it first, the wound's first-seen date
     * moves back, day 0 is the new first visit */
    char args[1024], err[512];
    snprintf(args, sizeof args,
             "visit '%s/series/visit_01' --db '%s' --patient P-0001 --wound W1 --date 2025-12-29 --note 'from paper'",
             g_dir, g_db);
    assert_int_equal(woundscan(args, NULL, err, sizeof err), 0);
    cJSON *h = history("");
    const cJSON *w = cJSON_GetArrayItem(cJSON_GetObjectItem(h, "wounds"), 0);
    const cJSON *vis = cJSON_GetObjectItem(w, "visits");
    assert_int_equal(cJSON_GetArraySize(vis), NVISITS + 1);
    assert_string_equal(cJSON_GetObjectItem(cJSON_GetArrayItem(vis, 0), "date")->valuestring, "2025-12-29");
    assert_near(num(cJSON_GetArrayItem(vis, 1), "day"), 7, 0);
    assert_near(num(cJSON_GetArrayItem(vis, NVISITS), "day"), 42, 0);
    cJSON_Delete(h);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_visits_within_single_capture_targets),
        cmocka_unit_test(test_healing_targets),
        cmocka_unit_test(test_forecast_one_visit_ahead),
        cmocka_unit_test(test_history_json_keys),
        cmocka_unit_test(test_fhir_export),
        cmocka_unit_test(test_pictures),
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_out_of_order),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
