/*
 * woundsim series: a healing wound visit by visit (sim/series.h).
 */
#include "sim/series.h"
#include "sim/export.h"
#include "sim/render.h"
#include "sim/rng.h"
#include "sim/truth.h"
#include "sim/util.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#define NPHI 256
#define MOD_PERIOD_DAYS 30.0
#define MOD_DEPTH 0.25
#define FLOOR_FRACTION 0.15

static double edge_gain(const sim_series_model *m, double phi)
{
    double g = 1;
    for (int k = 1; k <= 3; k++) {
        g += m->g_cos[k] * cos(k * phi) + m->g_sin[k] * sin(k * phi);
    }
    return g;
}

/* the time integral of the advance's speed modulation, days */
static double advance_time(const sim_series_model *m, double t)
{
    double w = 2 * M_PI / MOD_PERIOD_DAYS;
    return t + MOD_DEPTH / w * (cos(m->mod_phase) - cos(w * t + m->mod_phase));
}

static double radius_at(const sim_series_model *m, int j, double t, double v)
{
    double phi = 2 * M_PI * j / NPHI;
    double rc = m->r0[j] * exp(-m->contraction * t);
    double r = rc - v * edge_gain(m, phi) * advance_time(m, t);
    return fmax(r, FLOOR_FRACTION * rc);
}

double sim_series_radius(const sim_series_model *m, double phi, double day)
{
    /* the model is sampled at NPHI angles; between them linearly */
    double u = phi / (2 * M_PI) * NPHI;
    u -= NPHI * floor(u / NPHI);
    int j = (int)floor(u);
    double f = u - j;
    return (1 - f) * radius_at(m, j % NPHI, day, m->advance_mm_per_day) +
           f * radius_at(m, (j + 1) % NPHI, day, m->advance_mm_per_day);
}

/* the area inside the polar samples, mm² (the (s, t) plane's) */
static double polar_area(const sim_series_model *m, double t, double v)
{
    double a = 0;
    for (int j = 0; j < NPHI; j++) {
        double r = radius_at(m, j, t, v);
        a += 0.5 * r * r * (2 * M_PI / NPHI);
    }
    return a;
}

int sim_series_model_init(const sim_scene *base, double k, double last_day, uint64_t seed,
                          sim_series_model *m, char *err, size_t errlen)
{
    memset(m, 0, sizeof *m);
    if (!base->d.prepared || base->margin.kind == SIM_MARGIN_NONE) {
        return sim_fail(err, errlen, "the scene has no wound to heal");
    }
    if (!(k >= 0 && k <= 0.2) || !(last_day >= 0)) {
        return sim_fail(err, errlen, "k must be in [0, 0.2] per day");
    }
    m->k_per_day = k;
    m->contraction = 0.25 * k;
    sim_rng rng;
    sim_rng_seed(&rng, sim_rng_derive(seed, 300));
    /* three low harmonics of about 0.25 each, then scaled so that g stays in [0.4, 1.6] */
    for (int h = 1; h <= 3; h++) {
        double amp = 0.25 * (0.5 + sim_rng_uniform(&rng)) / h, ph = 2 * M_PI * sim_rng_uniform(&rng);
        m->g_cos[h] = amp * cos(ph);
        m->g_sin[h] = amp * sin(ph);
    }
    double gmax = 0;
    for (int j = 0; j < NPHI; j++) {
        gmax = fmax(gmax, fabs(edge_gain(m, 2 * M_PI * j / NPHI) - 1));
    }
    if (gmax > 0.6) {
        for (int h = 1; h <= 3; h++) {
            m->g_cos[h] *= 0.6 / gmax;
            m->g_sin[h] *= 0.6 / gmax;
        }
    }
    m->mod_phase = 2 * M_PI * sim_rng_uniform(&rng);
    m->mean_r0 = 0;
    for (int j = 0; j < NPHI; j++) {
        double dr;
        sim_margin_radius(base, 2 * M_PI * j / NPHI, &m->r0[j], &dr);
        m->mean_r0 += m->r0[j] / NPHI;
    }
    /* v: the area at the last visit is A0 exp(-K T) (bisection; the area falls with v) */
    double a0 = polar_area(m, 0, 0), target = a0 * exp(-k * last_day);
    double lo = 0, hi = 0;
    if (last_day > 0 && k > 0) {
        hi = 2 * m->mean_r0 / last_day;
        if (polar_area(m, last_day, hi) > target || polar_area(m, last_day, 0) < target) {
            return sim_fail(err, errlen,
                            "k = %g over %g days heals more than the model can (area to %.1f%%)", k,
                            last_day, 100 * exp(-k * last_day));
        }
        for (int it = 0; it < 80; it++) {
            double mid = 0.5 * (lo + hi);
            if (polar_area(m, last_day, mid) > target) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
    }
    m->advance_mm_per_day = 0.5 * (lo + hi);
    return 0;
}

int sim_series_scene(const sim_scene *base, const sim_series_model *m, double day, sim_scene *out,
                     char *err, size_t errlen)
{
    *out = *base;
    double mean = 0, r[NPHI];
    for (int j = 0; j < NPHI; j++) {
        r[j] = radius_at(m, j, day, m->advance_mm_per_day);
        mean += r[j] / NPHI;
    }
    double q = mean / m->mean_r0;
    sim_margin *g = &out->margin;
    g->kind = SIM_MARGIN_IRREGULAR;
    g->a_mm = base->margin.a_mm * q;
    g->b_mm = base->margin.b_mm * q;
    /* the log of the radius over the scaled ellipse, as 16 harmonics */
    double L[NPHI];
    double A = g->a_mm, B = g->b_mm, th = base->margin.angle_deg * M_PI / 180.0;
    for (int j = 0; j < NPHI; j++) {
        double phi = 2 * M_PI * j / NPHI, c = cos(phi - th), s = sin(phi - th);
        double re = A * B / sqrt(B * B * c * c + A * A * s * s);
        L[j] = log(r[j] / re);
    }
    g->shape_n = SIM_MAX_HARMONICS;
    for (int k = 0; k <= SIM_MAX_HARMONICS; k++) {
        double sc = 0, ss = 0;
        for (int j = 0; j < NPHI; j++) {
            double phi = 2 * M_PI * j / NPHI;
            sc += L[j] * cos(k * phi);
            ss += L[j] * sin(k * phi);
        }
        g->shape_cos[k] = (k == 0 ? 1.0 : 2.0) * sc / NPHI;
        g->shape_sin[k] = k == 0 ? 0 : 2.0 * ss / NPHI;
    }
    out->profile.depth_mm = base->profile.depth_mm * q;
    if (sim_scene_prepare(out, err, errlen) != 0) {
        return -1;
    }
    return 0;
}

/* ---- the command ------------------------------------------------------------------------- */

static const char *const g_help =
    "usage: woundsim series --scene NAME|FILE.json --visits N --interval-days D --k K --seed S\n"
    "                       --out DIR [--noise 0..3] [--start YYYY-MM-DD] [--quiet]\n"
    "Renders one capture per visit of a wound that heals by host-sim's own model (uneven\n"
    "margin advance plus contraction, area falling at roughly the rate K per day, depth\n"
    "shrinking with the mean radius) into DIR/visit_01 .. DIR/visit_NN, and DIR/series.json\n"
    "with each visit's day, date and true area and volume, K and k_fit_per_day (the\n"
    "least-squares slope of -ln(true area) against days).\n"
    "  --visits N          2 to 52\n"
    "  --interval-days D   days between visits, 1 to 60\n"
    "  --k K               the healing rate, 0 to 0.2 per day\n"
    "  --seed S            the margin's and the healing's seed, and the captures' noise\n"
    "  --noise L           realism level (default 2)\n"
    "  --start DATE        the first visit's date (default 2026-01-05)\n";

static int usage(FILE *errs, const char *what, const char *arg)
{
    fprintf(errs, "woundsim series: %s%s%s (woundsim series --help)\n", what, arg ? " " : "",
            arg ? arg : "");
    return 2;
}

static bool num_in(const char *s, double lo, double hi, double *v)
{
    char *end = NULL;
    errno = 0;
    double x = s != NULL ? strtod(s, &end) : NAN;
    if (s == NULL || end == s || *end != '\0' || errno != 0 || !(x >= lo && x <= hi)) {
        return false;
    }
    *v = x;
    return true;
}

/* day offsets from a start date as YYYY-MM-DD, through the C library's UTC calendar */
static bool date_plus(const char *start, double day, char out[16])
{
    struct tm tm;
    memset(&tm, 0, sizeof tm);
    int y, mo, d;
    char tail;
    if (sscanf(start, "%4d-%2d-%2d%c", &y, &mo, &d, &tail) != 3 || mo < 1 || mo > 12 || d < 1 ||
        d > 31 || y < 1970 || y > 9999) {
        return false;
    }
    tm.tm_year = y - 1900;
    tm.tm_mon = mo - 1;
    tm.tm_mday = d;
    tm.tm_hour = 12;
    time_t t = timegm(&tm);
    struct tm back;
    gmtime_r(&t, &back);
    if (back.tm_mday != d || back.tm_mon != mo - 1) {
        return false; /* 2026-02-30 and the like */
    }
    t += (time_t)llround(day) * 86400;
    gmtime_r(&t, &back);
    return strftime(out, 16, "%Y-%m-%d", &back) == 10;
}

/* writes and deletes the object; 0 or -1 */
static int write_json(const char *path, cJSON *obj)
{
    char *text = cJSON_Print(obj);
    cJSON_Delete(obj);
    FILE *f = text != NULL ? fopen(path, "w") : NULL;
    int bad = f == NULL || fprintf(f, "%s\n", text) < 0;
    if (f != NULL) {
        bad |= fclose(f) != 0;
    }
    free(text);
    return bad ? -1 : 0;
}

int sim_series_main(int argc, char **argv, FILE *out, FILE *errs)
{
    const char *scene = NULL, *dir = NULL, *start = "2026-01-05";
    double visits = 0, interval = 0, k = -1, noise = 2, seedd = -1;
    bool quiet = false;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            fputs(g_help, out);
            return 0;
        }
        if (strcmp(a, "--quiet") == 0) {
            quiet = true;
            continue;
        }
        if (strncmp(a, "--", 2) != 0) {
            return usage(errs, "unexpected argument", a);
        }
        if (v == NULL) {
            return usage(errs, "missing value of", a);
        }
        bool ok = true;
        if (strcmp(a, "--scene") == 0) {
            scene = v;
        } else if (strcmp(a, "--out") == 0) {
            dir = v;
        } else if (strcmp(a, "--start") == 0) {
            char tmp[16];
            start = v;
            ok = date_plus(v, 0, tmp);
        } else if (strcmp(a, "--visits") == 0) {
            ok = num_in(v, 2, SIM_SERIES_MAX_VISITS, &visits) && visits == floor(visits);
        } else if (strcmp(a, "--interval-days") == 0) {
            ok = num_in(v, 1, 60, &interval) && interval == floor(interval);
        } else if (strcmp(a, "--k") == 0) {
            ok = num_in(v, 0, 0.2, &k);
        } else if (strcmp(a, "--seed") == 0) {
            ok = num_in(v, 0, 4294967295.0, &seedd) && seedd == floor(seedd);
        } else if (strcmp(a, "--noise") == 0) {
            ok = num_in(v, 0, 3, &noise) && noise == floor(noise);
        } else {
            return usage(errs, "unknown option", a);
        }
        if (!ok) {
            fprintf(errs, "woundsim series: %s %s: out of range or malformed (woundsim series --help)\n", a, v);
            return 2;
        }
        i++;
    }
    if (scene == NULL || dir == NULL || visits == 0 || interval == 0 || k < 0 || seedd < 0) {
        return usage(errs, "--scene, --out, --visits, --interval-days, --k and --seed are required", NULL);
    }
    char err[512];
    sim_scene base;
    if (sim_scene_builtin(scene, &base) != 0) {
        size_t n = strlen(scene);
        if (n <= 5 || strcmp(scene + n - 5, ".json") != 0) {
            return usage(errs, "--scene: not a built-in scene or a .json file:", scene);
        }
        sim_scene_default(&base);
        if (sim_scene_load(scene, &base, err, sizeof err) != 0) {
            fprintf(errs, "woundsim series: %s\n", err);
            return 1;
        }
    }
    uint64_t seed = (uint64_t)seedd;
    base.seed = seed;
    int nv = (int)visits;
    double last = interval * (nv - 1);
    sim_series_model m;
    if (sim_scene_prepare(&base, err, sizeof err) != 0 ||
        sim_series_model_init(&base, k, last, seed, &m, err, sizeof err) != 0) {
        fprintf(errs, "woundsim series: %s\n", err);
        return 1;
    }
    struct stat st;
    if (stat(dir, &st) != 0 && mkdir(dir, 0777) != 0) {
        fprintf(errs, "woundsim series: %s: cannot create the directory (%s)\n", dir, strerror(errno));
        return 1;
    }
    sim_optics o;
    sim_optics_level((int)noise, &o);
    cJSON *root = cJSON_CreateObject();
    cJSON_AddStringToObject(root, "format", "woundsim-series");
    cJSON_AddNumberToObject(root, "version", 1);
    cJSON_AddStringToObject(root, "scene", base.name);
    cJSON_AddNumberToObject(root, "seed", (double)seed);
    cJSON_AddNumberToObject(root, "noise", noise);
    cJSON_AddNumberToObject(root, "interval_days", interval);
    cJSON_AddNumberToObject(root, "k_per_day", k);
    cJSON *jm = cJSON_AddObjectToObject(root, "model");
    cJSON_AddNumberToObject(jm, "contraction_per_day", m.contraction);
    cJSON_AddNumberToObject(jm, "advance_mm_per_day", m.advance_mm_per_day);
    cJSON *jv = cJSON_CreateArray();
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (int i = 0; i < nv; i++) {
        double day = interval * i;
        sim_scene sc;
        char name[32], path[4200], date[16], at[40];
        snprintf(name, sizeof name, "visit_%02d", i + 1);
        snprintf(path, sizeof path, "%s/%s", dir, name);
        date_plus(start, day, date);
        snprintf(at, sizeof at, "%sT10:00:00Z", date);
        if (sim_series_scene(&base, &m, day, &sc, err, sizeof err) != 0) {
            fprintf(errs, "woundsim series: %s day %g: %s\n", name, day, err);
            cJSON_Delete(root);
            cJSON_Delete(jv);
            return 1;
        }
        snprintf(sc.name, sizeof sc.name, "%.40s-%s", base.name, name);
        sim_export_opts x;
        sim_export_defaults(&x);
        x.seed = seed * 1000u + (uint64_t)i;
        x.captured_at = at;
        sim_export_result res;
        if (sim_export_capture(&sc, &o, &x, path, &res, err, sizeof err) != 0) {
            fprintf(errs, "woundsim series: %s: %s\n", name, err);
            cJSON_Delete(root);
            cJSON_Delete(jv);
            return 1;
        }
        const sim_metrics *t = &res.truth.m;
        cJSON *e = cJSON_CreateObject();
        cJSON_AddStringToObject(e, "dir", name);
        cJSON_AddNumberToObject(e, "day", day);
        cJSON_AddStringToObject(e, "date", date);
        cJSON_AddNumberToObject(e, "area_mm2", t->area_mm2);
        cJSON_AddNumberToObject(e, "volume_mm3", t->volume_mm3);
        cJSON_AddNumberToObject(e, "max_depth_mm", t->max_depth_mm);
        cJSON_AddNumberToObject(e, "perimeter_mm", t->perimeter_mm);
        cJSON_AddItemToArray(jv, e);
        double y = -log(t->area_mm2);
        sx += day;
        sy += y;
        sxx += day * day;
        sxy += day * y;
        if (!quiet) {
            fprintf(out, "woundsim series: %s day %g (%s): area %.1f mm², volume %.1f mm³ (%.1f s)\n",
                    name, day, date, t->area_mm2, t->volume_mm3, res.total_wall_s);
        }
    }
    double kfit = (nv * sxy - sx * sy) / (nv * sxx - sx * sx);
    cJSON_AddNumberToObject(root, "k_fit_per_day", kfit);
    cJSON_AddItemToObject(root, "visits", jv);
    char path[4200];
    snprintf(path, sizeof path, "%s/series.json", dir);
    if (write_json(path, root) != 0) {
        fprintf(errs, "woundsim series: %s: cannot write\n", path);
        return 1;
    }
    if (!quiet) {
        fprintf(out, "woundsim series: wrote %d visits and %s (k %.4f/day, fitted to the truth %.4f/day)\n",
                nv, path, k, kfit);
    }
    return 0;
}
