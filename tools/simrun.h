/*
 * One simulated capture, scanned and measured by the firmware, for the operating-envelope
 * and sequence-table tools (tools/envelope.c, tools/seqtable.c): a built-in scene at the
 * facing pose, a realism level, a pattern set, and hand motion per unit time, rendered on
 * the fly through the simulated HAL device (no files), decoded and measured with the true
 * outline, and compared with the truth at the nominal pose (the sequence's mean pose).
 *
 * Static functions in a header, shared by the two programs of tools/ (each C file there is a
 * program of its own).
 */
#ifndef WOUNDSCAN_TOOLS_SIMRUN_H
#define WOUNDSCAN_TOOLS_SIMRUN_H

#include "fw/measure.h"
#include "fw/scan.h"
#include "hal/capture.h"
#include "sim/export.h"
#include "sim/render.h"
#include "sim/scene.h"
#include "sim/simhal.h"
#include "sim/truth.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

/* what to render */
typedef struct sr_cell {
    char scene[32];
    char patterns[32];     /* a pde_pattern_named_set name */
    int level;             /* 0..4 */
    double tremor_rms_mm;  /* motion per unit time; < 0: the level's own */
    double drift_mm_s;     /* < 0: the level's own */
    bool no_level_tremor;  /* drop the level's per-sequence tremor (level 3) */
    uint64_t seed;
} sr_cell;

/* what came of it (plain data: results cross a fork through a file) */
typedef struct sr_result {
    bool scanned, measured;
    char why[240];         /* the refusal (scan or measurement), or another failure */
    int frames;
    double valid_margin;   /* lit pixels inside the true margin with a point / lit inside */
    double valid_lit;      /* the scan's valid / lit */
    double depth_rms;      /* camera Z against the truth over tissue pixels valid in both, mm */
    double depth_mad;      /* median |error|, mm */
    double area_pct, volume_pct;
    double seconds;
} sr_result;

static double sr_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void sr_why(sr_result *r, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(r->why, sizeof r->why, fmt, ap);
    va_end(ap);
}

static int sr_cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* the truth maps at the nominal pose: tissue depth, lit, inside the margin */
static int sr_truth(const sim_scene *sc, const sim_optics *o, float **z, uint8_t **lit, uint8_t **wound)
{
    char err[256];
    sim_renderer *r = sim_renderer_create(sc, o, err, sizeof err);
    if (r == NULL || sim_renderer_set_pose(r, NULL) != 0) {
        sim_renderer_destroy(r);
        return -1;
    }
    const sim_geom *g = sim_renderer_geom(r);
    size_t n = (size_t)g->width * (size_t)g->height;
    *z = malloc(n * sizeof **z);
    *lit = malloc(n);
    *wound = malloc(n);
    if (*z == NULL || *lit == NULL || *wound == NULL) {
        sim_renderer_destroy(r);
        return -1;
    }
    const double pw = sc->rig.projector.width - 0.5, ph = sc->rig.projector.height - 0.5;
    for (size_t k = 0; k < n; k++) {
        (*z)[k] = g->z[k];
        (*lit)[k] = (g->flags[k] & (SIM_PX_HIT | SIM_PX_LIT)) == (SIM_PX_HIT | SIM_PX_LIT) && g->u[k] >= -0.5f &&
                    g->u[k] < pw && g->v[k] >= -0.5f && g->v[k] < ph;
        (*wound)[k] = (g->flags[k] & SIM_PX_WOUND) != 0;
    }
    sim_renderer_destroy(r);
    return 0;
}

/* renders, scans and measures one cell */
static void sr_run(const sr_cell *c, sr_result *res)
{
    memset(res, 0, sizeof *res);
    res->valid_margin = res->valid_lit = res->depth_rms = res->depth_mad = NAN;
    res->area_pct = res->volume_pct = NAN;
    double t0 = sr_now();
    sim_scene sc;
    char err[512];
    if (sim_scene_builtin(c->scene, &sc) != 0) {
        sr_why(res, "'%s' is not a built-in scene", c->scene);
        return;
    }
    sim_suite_pose('a', &sc);
    const char *rig = sim_rig_for(c->patterns, c->level);
    if (rig != NULL) {
        sim_rig_named(rig, &sc);
    }
    if (sim_scene_prepare(&sc, err, sizeof err) != 0) {
        sr_why(res, "%s", err);
        return;
    }
    sim_optics o;
    if (sim_optics_level(c->level, &o) != 0) {
        sr_why(res, "no level %d", c->level);
        return;
    }
    if (c->no_level_tremor) {
        o.tremor_mm = o.tremor_deg = 0;
    }
    if (c->tremor_rms_mm >= 0) {
        o.tremor_rms_mm = c->tremor_rms_mm;
    }
    if (c->drift_mm_s >= 0) {
        o.drift_mm_s = c->drift_mm_s;
    }
    static pde_pattern pats[SIM_MAX_PATTERNS];
    int np = 0;
    if (sim_patterns_resolve(c->patterns, &sc.rig, pats, SIM_MAX_PATTERNS, &np, err, sizeof err) != 0) {
        sr_why(res, "%s", err);
        return;
    }
    res->frames = np;
    sim_device simdev;
    if (sim_device_init(&simdev, &sc, &o, c->seed, err, sizeof err) != 0) {
        sr_why(res, "%s", err);
        return;
    }
    hal_capture *desc = calloc(1, sizeof *desc);
    sim_truth truth;
    sim_export_opts xo;
    sim_export_defaults(&xo);
    xo.seed = c->seed;
    float *tz = NULL;
    uint8_t *tlit = NULL, *twound = NULL;
    fw_scan s;
    memset(&s, 0, sizeof s);
    bool have_scan = false;
    if (desc == NULL || sim_truth_compute(&sc, xo.truth_resolution, 0, &truth) != 0 ||
        sim_export_describe(&sc, &xo, &truth, pats, np, desc) != 0 || sr_truth(&sc, &o, &tz, &tlit, &twound) != 0) {
        sr_why(res, "the scene could not be described");
        goto out;
    }
    snprintf(desc->dir, sizeof desc->dir, "sim:%s,noise=%d,patterns=%s", c->scene, c->level, c->patterns);
    hal_device dev;
    memset(&dev, 0, sizeof dev);
    dev.camera = sim_device_camera(&simdev);
    dev.projector = sim_device_projector(&simdev);
    dev.clock = sim_device_clock(&simdev);
    dev.rig = &sc.rig;
    dev.black_level = sc.sensor.black_level;
    dev.capture = desc;
    dev.patterns = pats;
    dev.npatterns = np;
    fw_scan_opts so = fw_scan_defaults();
    if (fw_scan_run(&dev, &so, &s, err, sizeof err) != 0) {
        sr_why(res, "%s", err);
        goto out;
    }
    have_scan = true;
    res->scanned = true;
    res->valid_lit = s.valid_fraction;
    size_t n = (size_t)s.width * (size_t)s.height, in = 0, in_valid = 0, both = 0;
    double ss = 0;
    double *ae = malloc(n * sizeof *ae);
    for (size_t k = 0; k < n; k++) {
        bool valid = isfinite(s.Z[k]);
        if (tlit[k] && twound[k]) {
            in++;
            in_valid += valid;
        }
        if (tlit[k] && valid && isfinite(tz[k])) {
            double e = (double)s.Z[k] - (double)tz[k];
            ss += e * e;
            if (ae != NULL) {
                ae[both] = fabs(e);
            }
            both++;
        }
    }
    res->valid_margin = in ? (double)in_valid / (double)in : NAN;
    res->depth_rms = both ? sqrt(ss / (double)both) : NAN;
    if (ae != NULL && both > 0) {
        qsort(ae, both, sizeof *ae, sr_cmp);
        res->depth_mad = ae[both / 2];
    }
    free(ae);
    if (desc->has_truth_metrics && desc->truth.area_mm2 > 0 && desc->outline_n > 0) {
        fw_measurement m;
        fw_measure_opts mo = fw_measure_defaults();
        int rc = fw_measure(&s, desc, &mo, &m, err, sizeof err);
        if (rc == 0) {
            res->measured = true;
            res->area_pct = 100.0 * (m.report.m.area_mm2 - desc->truth.area_mm2) / desc->truth.area_mm2;
            res->volume_pct = 100.0 * (m.report.m.volume_mm3 - desc->truth.volume_mm3) / desc->truth.volume_mm3;
        } else {
            sr_why(res, "%s", err);
        }
        fw_measurement_free(&m);
    }
out:
    if (have_scan) {
        fw_scan_free(&s);
    }
    sim_device_free(&simdev);
    if (desc != NULL) {
        hal_capture_free(desc);
    }
    free(desc);
    free(tz);
    free(tlit);
    free(twound);
    res->seconds = sr_now() - t0;
}

/* Runs every cell, in `jobs` processes: worker w takes cells w, w + jobs, ... and writes
 * (index, result) records to its own temporary file, which the parent reads back.
 * progress(i, result) is called in the worker as each cell ends. Returns 0, or -1 when
 * a worker could not be started or ended early (its cells keep why = "not run"). */
static int sr_run_all(const sr_cell *cells, int n, int jobs, sr_result *out,
                      void (*progress)(const sr_cell *, const sr_result *))
{
    for (int i = 0; i < n; i++) {
        memset(&out[i], 0, sizeof out[i]);
        snprintf(out[i].why, sizeof out[i].why, "not run");
    }
    if (jobs <= 1) {
        for (int i = 0; i < n; i++) {
            sr_run(&cells[i], &out[i]);
            progress(&cells[i], &out[i]);
        }
        return 0;
    }
    if (jobs > 16) {
        jobs = 16;
    }
    FILE *f[16];
    pid_t pid[16];
    int started = 0, rc = 0;
    for (int w = 0; w < jobs; w++) {
        f[w] = tmpfile();
        fflush(stdout);
        fflush(stderr);
        pid[w] = f[w] != NULL ? fork() : -1;
        if (pid[w] < 0) {
            if (f[w] != NULL) {
                fclose(f[w]);
            }
            rc = -1;
            break;
        }
        started++;
        if (pid[w] == 0) {
            for (int i = w; i < n; i += jobs) {
                sr_result r;
                sr_run(&cells[i], &r);
                progress(&cells[i], &r);
                int32_t idx = i;
                if (fwrite(&idx, sizeof idx, 1, f[w]) != 1 || fwrite(&r, sizeof r, 1, f[w]) != 1) {
                    _exit(1);
                }
            }
            _exit(fflush(f[w]) == 0 ? 0 : 1);
        }
    }
    for (int w = 0; w < started; w++) {
        int st = 0;
        waitpid(pid[w], &st, 0);
        rewind(f[w]);
        int32_t idx;
        sr_result r;
        while (fread(&idx, sizeof idx, 1, f[w]) == 1 && fread(&r, sizeof r, 1, f[w]) == 1) {
            if (idx >= 0 && idx < n) {
                out[idx] = r;
            }
        }
        if (!WIFEXITED(st) || WEXITSTATUS(st) != 0) {
            rc = -1;
        }
        fclose(f[w]);
    }
    return rc;
}

/* a signed percentage, "-" when not a number */
static void sr_pct(char *buf, size_t len, double v)
{
    if (isfinite(v)) {
        snprintf(buf, len, "%+.2f", v);
    } else {
        snprintf(buf, len, "-");
    }
}

/* A refusal as a markdown table cell (pipes replaced). */
static void sr_short_why(char *buf, size_t len, const char *why)
{
    snprintf(buf, len, "%s", why);
    /* markdown tables: no pipes */
    for (char *p = buf; *p != '\0'; p++) {
        if (*p == '|') {
            *p = '/';
        }
    }
}

/* --seed and --jobs values: true when v is an integer >= 0 (seed) or 1..16 (jobs) */
static bool sr_parse_seed(const char *v, unsigned long long *seed)
{
    char *end;
    errno = 0;
    *seed = strtoull(v, &end, 10);
    return *v != '\0' && *v != '-' && *end == '\0' && errno == 0;
}

static bool sr_parse_jobs(const char *v, long *jobs)
{
    char *end;
    errno = 0;
    *jobs = strtol(v, &end, 10);
    return *v != '\0' && *end == '\0' && errno == 0 && *jobs >= 1 && *jobs <= 16;
}

/* The options both tools take: --seed S, --jobs N, --markdown FILE, with value v.
 * Returns 1 when a is one of them (its value stored), 0 when it is not, 2 after a
 * one-line usage error on stderr (the exit status). */
static int sr_common_option(const char *prog, const char *a, const char *v, unsigned long long *seed, long *jobs,
                            const char **md)
{
    if (strcmp(a, "--seed") == 0) {
        if (!sr_parse_seed(v, seed)) {
            fprintf(stderr, "%s: --seed: expected an integer >= 0: %s (%s --help)\n", prog, v, prog);
            return 2;
        }
        return 1;
    }
    if (strcmp(a, "--jobs") == 0) {
        if (!sr_parse_jobs(v, jobs)) {
            fprintf(stderr, "%s: --jobs: expected 1 to 16: %s (%s --help)\n", prog, v, prog);
            return 2;
        }
        return 1;
    }
    if (strcmp(a, "--markdown") == 0) {
        *md = v;
        return 1;
    }
    return 0;
}

#endif
