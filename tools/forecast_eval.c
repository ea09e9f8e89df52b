/*
 * forecast_eval: the shape forecast (pdecore/forecast.h) one visit ahead on host-sim's
 * healing series (issue 16, "Forecast"). A report, not a test.
 *
 * Each series is host-sim's healing model (sim/series.h: uneven margin advance plus
 * contraction, not exponential) on a built-in scene, for a seed and a rate K, with weekly
 * visits. A visit's "measurement" is its true margin (256 vertices in the skin's plane)
 * with seeded radial noise of --noise mm RMS per vertex (a clinician-like trace), its
 * area the polygon's, its depth and volume the true ones (sim/truth.h on the visit's
 * scene) with 3% noise. The forecast sees only
 * those: fitted on visits 1..k (k >= 3), it forecasts visit k + 1, which is compared with
 * that visit's true margin (IoU), area and depth. Against it:
 *   - exponential: the firmware's robust exponential fit of the areas alone
 *     (fw_heal_fit_log, the history's k) extrapolated to the date, its margin the latest
 *     one scaled about its centroid to that area;
 *   - unchanged: the latest visit as it was.
 *
 *   forecast_eval [--quick] [--markdown FILE] [--noise MM] [--visits N]
 * Exit status: 0 the report was made (whatever it says), 1 failure, 2 usage error.
 */
#include "fw/healing.h"
#include "pdecore/forecast.h"
#include "sim/rng.h"
#include "sim/scene.h"
#include "sim/series.h"
#include "sim/truth.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define NT 256   /* the true margin's vertices */
#define M 64     /* the forecast's samples */
#define NQ 1024  /* the IoU's rays */
#define MAXV 16

static const char *const usage_text =
    "usage: forecast_eval [--quick] [--markdown FILE] [--noise MM] [--visits N]\n"
    "  --quick          two seeds and one rate per scene\n"
    "  --markdown FILE  also write the tables as markdown (for docs/results.md)\n"
    "  --noise MM       the traced margin's radial noise, RMS per vertex (default 0.2)\n"
    "  --visits N       weekly visits per series, 5..16 (default 8)\n";

typedef struct stats {
    double *v;
    int n, cap;
} stats;

static void push(stats *s, double x)
{
    if (s->n == s->cap) {
        s->cap = s->cap ? 2 * s->cap : 64;
        s->v = realloc(s->v, (size_t)s->cap * sizeof *s->v);
        if (s->v == NULL) {
            fprintf(stderr, "forecast_eval: out of memory\n");
            exit(1);
        }
    }
    s->v[s->n++] = x;
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double quant(stats *s, double q)
{
    if (s->n == 0) {
        return NAN;
    }
    qsort(s->v, (size_t)s->n, sizeof *s->v, cmp_d);
    double p = q * (s->n - 1);
    int i = (int)floor(p);
    return i + 1 < s->n ? s->v[i] + (p - i) * (s->v[i + 1] - s->v[i]) : s->v[i];
}

/* IoU of two closed polygons star-shaped about (cx, cy): both resampled on NQ rays */
static double iou(const pde_real *a, int na, const pde_real *b, int nb, double cx, double cy)
{
    static pde_real ra[NQ], rb[NQ];
    if (pde_forecast_polar_from_polygon(a, na, (pde_real)cx, (pde_real)cy, NQ, ra) != 0 ||
        pde_forecast_polar_from_polygon(b, nb, (pde_real)cx, (pde_real)cy, NQ, rb) != 0) {
        return NAN;
    }
    double in = 0, un = 0;
    for (int j = 0; j < NQ; j++) {
        double lo = fmin(ra[j], rb[j]), hi = fmax(ra[j], rb[j]);
        in += lo * lo;
        un += hi * hi;
    }
    return in / un;
}

static double poly_area(const pde_real *xy, int n)
{
    pde_real cx, cy, a = 0;
    return pde_forecast_polygon_centroid(xy, n, &cx, &cy, &a) == 0 ? fabs((double)a) : NAN;
}

typedef struct group {
    char name[64];
    stats iou_pde, iou_exp, iou_same, err_pde, err_exp, err_same, depth_pde, cover, vol_pde, vol_exp;
    stats cpu_ms, halfwidth;
    int pde_better, forecasts, refused;
} group;

static void group_add(group *g, const group *x)
{
    const stats *src[] = {&x->iou_pde, &x->iou_exp, &x->iou_same, &x->err_pde, &x->err_exp,
                          &x->err_same, &x->depth_pde, &x->cover, &x->vol_pde, &x->vol_exp};
    stats *dst[] = {&g->iou_pde, &g->iou_exp, &g->iou_same, &g->err_pde, &g->err_exp,
                    &g->err_same, &g->depth_pde, &g->cover, &g->vol_pde, &g->vol_exp};
    for (int k = 0; k < 10; k++) {
        for (int i = 0; i < src[k]->n; i++) {
            push(dst[k], src[k]->v[i]);
        }
    }
    for (int i = 0; i < x->cpu_ms.n; i++) {
        push(&g->cpu_ms, x->cpu_ms.v[i]);
    }
    for (int i = 0; i < x->halfwidth.n; i++) {
        push(&g->halfwidth, x->halfwidth.v[i]);
    }
    g->pde_better += x->pde_better;
    g->forecasts += x->forecasts;
    g->refused += x->refused;
}

/* one series: every one-visit-ahead forecast from 3 visits on, into g */
static int run_series(const char *scene, uint64_t seed, double k, int nv, double noise, group *g)
{
    sim_scene base;
    char err[256];
    if (sim_scene_builtin(scene, &base) != 0) {
        fprintf(stderr, "forecast_eval: no scene %s\n", scene);
        return -1;
    }
    base.seed = seed;
    sim_series_model mdl;
    double interval = 7, last = interval * (nv - 1);
    if (sim_scene_prepare(&base, err, sizeof err) != 0 ||
        sim_series_model_init(&base, k, last, seed, &mdl, err, sizeof err) != 0) {
        fprintf(stderr, "forecast_eval: %s seed %llu k %.3f: %s (skipped)\n", scene,
                (unsigned long long)seed, k, err);
        return 0;
    }
    static pde_real truth[MAXV][2 * NT], meas[MAXV][2 * NT], radii[MAXV * M];
    pde_real day[MAXV], area[MAXV], depth[MAXV], vol[MAXV], cxs[MAXV], cys[MAXV];
    double tarea[MAXV], tdepth[MAXV], tvol[MAXV];
    sim_rng rng;
    sim_rng_seed(&rng, sim_rng_derive(seed, 1600 + (uint64_t)llround(k * 1000)));
    for (int i = 0; i < nv; i++) {
        double t = interval * i, mean = 0;
        for (int j = 0; j < NT; j++) {
            double phi = 2 * M_PI * j / NT, r = sim_series_radius(&mdl, phi, t);
            mean += r / NT;
            truth[i][2 * j] = (pde_real)(r * cos(phi));
            truth[i][2 * j + 1] = (pde_real)(r * sin(phi));
            double rn = fmax(r + noise * sim_rng_normal(&rng), 0.05 * r);
            meas[i][2 * j] = (pde_real)(rn * cos(phi));
            meas[i][2 * j + 1] = (pde_real)(rn * sin(phi));
        }
        day[i] = (pde_real)t;
        tarea[i] = poly_area(truth[i], NT);
        area[i] = (pde_real)poly_area(meas[i], NT);
        tdepth[i] = base.profile.depth_mm * mean / mdl.mean_r0;
        depth[i] = (pde_real)(tdepth[i] * (1 + 0.03 * sim_rng_normal(&rng)));
        sim_scene sc;
        sim_truth tt;
        if (sim_series_scene(&base, &mdl, t, &sc, err, sizeof err) != 0 ||
            sim_truth_compute(&sc, 1, 0, &tt) != 0) {
            fprintf(stderr, "forecast_eval: %s day %g: no truth (%s)\n", scene, t, err);
            return -1;
        }
        tvol[i] = tt.m.volume_mm3;
        vol[i] = (pde_real)(tvol[i] * (1 + 0.03 * sim_rng_normal(&rng)));
        pde_real a;
        if (pde_forecast_polygon_centroid(meas[i], NT, &cxs[i], &cys[i], &a) != 0 ||
            pde_forecast_polar_from_polygon(meas[i], NT, cxs[i], cys[i], M, radii + i * M) != 0) {
            fprintf(stderr, "forecast_eval: %s: visit %d's margin is not star-shaped\n", scene, i + 1);
            return -1;
        }
    }
    size_t wb = pde_forecast_workspace_size(nv, M, NULL);
    void *work = malloc(wb);
    if (work == NULL) {
        return -1;
    }
    for (int kk = PDE_FORECAST_MIN_VISITS - 1; kk + 1 < nv; kk++) {
        int n = kk + 1; /* visits 0..kk */
        pde_forecast_series s = {n, M, day, radii, area, NULL, depth, vol};
        pde_forecast_fit f;
        pde_real r[M];
        pde_forecast_out o;
        memset(&o, 0, sizeof o);
        o.r = r;
        struct timespec c0, c1;
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c0);
        int e = pde_forecast_fit_series(&s, NULL, work, wb, &f);
        if (e == 0) {
            e = pde_forecast_predict(&s, &f, day[kk + 1], work, wb, &o);
        }
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c1);
        push(&g->cpu_ms, 1e3 * (double)(c1.tv_sec - c0.tv_sec) + 1e-6 * (double)(c1.tv_nsec - c0.tv_nsec));
        g->forecasts++;
        if (e != 0) {
            g->refused++;
            fprintf(stderr, "forecast_eval: %s seed %llu k %.3f visit %d: %s\n", scene,
                    (unsigned long long)seed, k, kk + 2, pde_strerror(e));
            continue;
        }
        double cx = cxs[kk], cy = cys[kk];
        pde_real fc[2 * M], ex[2 * NT];
        for (int j = 0; j < M; j++) {
            double phi = 2 * M_PI * j / M;
            fc[2 * j] = (pde_real)(cx + r[j] * cos(phi));
            fc[2 * j + 1] = (pde_real)(cy + r[j] * sin(phi));
        }
        /* the exponential of the areas alone */
        double t[MAXV], y[MAXV], sd[MAXV];
        for (int i = 0; i < n; i++) {
            t[i] = day[i];
            y[i] = area[i];
            sd[i] = NAN;
        }
        fw_heal_fit fit, vfit;
        fw_heal_fit_log(t, y, sd, n, &fit);
        double yv[MAXV];
        for (int i = 0; i < n; i++) {
            yv[i] = vol[i];
        }
        fw_heal_fit_log(t, yv, sd, n, &vfit);
        double vexp = vfit.ok ? exp(vfit.ln_mid - vfit.k * (day[kk + 1] - vfit.t_mid)) : vol[kk];
        double aexp = fit.ok ? exp(fit.ln_mid - fit.k * (day[kk + 1] - fit.t_mid)) : area[kk];
        double q = sqrt(aexp / area[kk]);
        for (int j = 0; j < NT; j++) {
            ex[2 * j] = (pde_real)(cx + q * (meas[kk][2 * j] - cx));
            ex[2 * j + 1] = (pde_real)(cy + q * (meas[kk][2 * j + 1] - cy));
        }
        const pde_real *tr = truth[kk + 1];
        double at = tarea[kk + 1];
        double ip = iou(fc, M, tr, NT, cx, cy), ie = iou(ex, NT, tr, NT, cx, cy);
        double is = iou(meas[kk], NT, tr, NT, cx, cy);
        double ep = 100 * fabs(o.area_mm2 - at) / at, ee = 100 * fabs(aexp - at) / at;
        push(&g->iou_pde, ip);
        push(&g->iou_exp, ie);
        push(&g->iou_same, is);
        push(&g->err_pde, ep);
        push(&g->err_exp, ee);
        push(&g->err_same, 100 * fabs(area[kk] - at) / at);
        push(&g->depth_pde, 100 * fabs(o.depth_mm - tdepth[kk + 1]) / tdepth[kk + 1]);
        push(&g->cover, at >= o.area_lo && at <= o.area_hi ? 1 : 0);
        push(&g->halfwidth, 50 * (o.area_hi - o.area_lo) / o.area_mm2);
        push(&g->vol_pde, 100 * fabs(o.volume_mm3 - tvol[kk + 1]) / tvol[kk + 1]);
        push(&g->vol_exp, 100 * fabs(vexp - tvol[kk + 1]) / tvol[kk + 1]);
        g->pde_better += ep < ee;
    }
    free(work);
    return 0;
}

static void row(FILE *f, bool md, const group *g)
{
    group *x = (group *)g; /* quant sorts the samples in place */
    int n = x->iou_pde.n;
    double cov = 0;
    for (int i = 0; i < x->cover.n; i++) {
        cov += x->cover.v[i];
    }
    cov = x->cover.n ? 100 * cov / x->cover.n : NAN;
    const char *fmt = md ? "| %s | %d | %.3f | %.3f | %.3f | %.3f | %.1f | %.1f | %.1f | %.1f | %.1f | %d/%d | %.0f%% (±%.1f%%) | %.1f | %.1f | %.1f |\n"
                         : "%-22s %4d  %.3f %.3f %.3f  min %.3f  %5.1f %5.1f %5.1f  max %5.1f %5.1f  %3d/%-3d  %3.0f%% ±%4.1f%%  %5.1f  %5.1f %5.1f\n";
    fprintf(f, fmt, x->name, n, quant(&x->iou_pde, 0.5), quant(&x->iou_exp, 0.5), quant(&x->iou_same, 0.5),
            quant(&x->iou_pde, 0), quant(&x->err_pde, 0.5), quant(&x->err_exp, 0.5),
            quant(&x->err_same, 0.5), quant(&x->err_pde, 1), quant(&x->err_exp, 1), x->pde_better, n,
            cov, quant(&x->halfwidth, 0.5), quant(&x->depth_pde, 0.5), quant(&x->vol_pde, 0.5), quant(&x->vol_exp, 0.5));
}

static void header(FILE *f, bool md)
{
    if (md) {
        fputs("| series | forecasts | IoU PDE | IoU exp | IoU unchanged | IoU PDE worst | area err PDE % | "
              "area err exp % | area err unchanged % | worst PDE % | worst exp % | PDE closer | "
              "band holds truth (median half-width) | depth err PDE % | volume err PDE % | volume err exp % |\n", f);
        fprintf(f, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    } else {
        fprintf(f, "%-22s %4s  %-17s  %-9s  %-17s  %-15s  %-7s  %-4s  %s  %s\n", "series", "n",
                "IoU pde/exp/same", "", "area err % pde/exp/same", "worst pde/exp", "pde<exp",
                "band", "depth %", "volume % pde/exp");
    }
}

int main(int argc, char **argv)
{
    const char *md_path = NULL;
    bool quick = false;
    double noise = 0.2;
    int nv = 8;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--quick") == 0) {
            quick = true;
        } else if (strcmp(a, "--markdown") == 0 && v != NULL) {
            md_path = v;
            i++;
        } else if (strcmp(a, "--noise") == 0 && v != NULL && (noise = atof(v)) >= 0 && noise <= 3) {
            i++;
        } else if (strcmp(a, "--visits") == 0 && v != NULL && (nv = atoi(v)) >= 5 && nv <= MAXV) {
            i++;
        } else {
            fputs(usage_text, strcmp(a, "--help") == 0 ? stdout : stderr);
            return strcmp(a, "--help") == 0 ? 0 : 2;
        }
    }
    static const char *const scenes[] = {"limb-ulcer", "heel-ulcer", "shallow-abrasion",
                                         "deep-crater", "bowl-plane", "bowl-limb", "granulating"};
    const int nsc = (int)(sizeof scenes / sizeof scenes[0]);
    const double rates[] = {0.02, 0.04};
    int nseeds = quick ? 2 : 5, nrates = quick ? 1 : 2;
    group *gs = calloc((size_t)nsc + 2, sizeof *gs);
    if (gs == NULL) {
        return 1;
    }
    group *all = &gs[nsc], *rec = &gs[nsc + 1];
    snprintf(all->name, sizeof all->name, "all");
    snprintf(rec->name, sizeof rec->name, "records issue's series");
    for (int s = 0; s < nsc; s++) {
        snprintf(gs[s].name, sizeof gs[s].name, "%s", scenes[s]);
        for (int seed = 1; seed <= nseeds; seed++) {
            for (int ki = 0; ki < nrates; ki++) {
                if (run_series(scenes[s], (uint64_t)seed, rates[ki], nv, noise, &gs[s]) != 0) {
                    return 1;
                }
            }
        }
        group_add(all, &gs[s]);
    }
    /* the records issue's own series: limb-ulcer, 6 weekly visits, K 0.03, seed 1 */
    if (run_series("limb-ulcer", 1, 0.03, 6, noise, rec) != 0) {
        return 1;
    }
    char note[512];
    snprintf(note, sizeof note,
             "One visit ahead (7 days), fitted on visits 1..k for every k >= 3; %d weekly visits, "
             "seeds 1..%d, K %s per day; traced margins with %.2f mm radial noise per vertex, "
             "depth and volume with 3%% noise. IoU and errors are medians unless marked; \"PDE closer\": "
             "forecasts whose area error is below the exponential's.",
             nv, nseeds, quick ? "0.02" : "0.02 and 0.04", noise);
    printf("%s\n\n", note);
    header(stdout, false);
    for (int s = 0; s < nsc + 2; s++) {
        row(stdout, false, &gs[s]);
    }
    int refused = all->refused + rec->refused;
    printf("refused: %d of %d forecasts\n", refused, all->forecasts + rec->forecasts);
    char cpu[160];
    snprintf(cpu, sizeof cpu, "fit + forecast, CPU time (pdecore double, this machine): median %.1f ms, "
             "largest %.1f ms", quant(&all->cpu_ms, 0.5), quant(&all->cpu_ms, 1));
    printf("%s\n", cpu);
    if (md_path != NULL) {
        FILE *f = fopen(md_path, "w");
        if (f == NULL) {
            fprintf(stderr, "forecast_eval: %s: cannot write\n", md_path);
            return 1;
        }
        fprintf(f, "### Forecast one visit ahead\n\n%s\n\n", note);
        header(f, true);
        for (int s = 0; s < nsc + 2; s++) {
            row(f, true, &gs[s]);
        }
        fprintf(f, "\nRefused: %d of %d forecasts. %s.\n", refused, all->forecasts + rec->forecasts, cpu);
        fclose(f);
    }
    return 0;
}
