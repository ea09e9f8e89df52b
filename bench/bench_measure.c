/*
 * The whole measurement from capture files to report, on one core (issue 6 "Speed":
 * target <= 50 ms, median): a host-sim capture is written to a scratch directory, then
 * each run reads the manifest, replays the frames through the HAL into the streaming
 * decoder (fw_scan_run), measures (fw_measure) and writes the JSON report. Prints one
 * JSON line per capture with the median wall and CPU time and the median of each stage,
 * cold ("measure_capture_files": the one-shot calls, as `woundscan measure` runs once
 * per process) and for a device's steady state ("measure_capture_files_steady", the
 * headline: the second and later measurements in one persistent context, fw/ctx.h:
 * nothing allocated, the triangulator kept for the calibration):
 *   {"bench": "measure_capture_files", "scene": ..., "median_ms": ..., "cpu_ms": ...,
 *    "read_ms", "session_decode_ms", "triangulate_ms", "fill_ms", "margin_ms", "lid_ms",
 *    "metrics_ms", "model_ms", "record_ms", "report_ms", "sys_ms", "minor_faults", "runs"}
 * (cpu_ms: this thread's CPU time, user + system; sys_ms and minor_faults show what the
 * stages' fresh allocations cost in page faults: every stage allocates its workspace per
 * call, where the device would allocate once at start-up)
 * Each for the default rig (an ideal pinhole) and, with names ending in "_distorted",
 * for issue 11's lens distortion on camera and projector (sim_rig_named "opencv46":
 * camera k1 -0.08, k2 0.05, p1 0.0005, p2 -0.0003; projector 0.03, -0.01; the targets
 * of <= 50 ms steady and <= 100 ms one-shot are for this rig); "rig" names it.
 * And, from the same real capture loaded in memory, the decode + triangulation alone
 * ("decode_triangulate_1280x800_sim_capture": pde_sl_fx_decode + fw_scan_triangulate,
 * with ns per pixel per frame and the ratio to a plain read of the frames).
 */
#define _GNU_SOURCE
#include "bench.h"
#include "fw/measure.h"
#include "fw/report.h"
#include "fw/scan.h"
#include "hal/backend.h"
#include "hal/capture.h"
#include "sim/export.h"
#include "sim/render.h"
#include "sim/scene.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <limits.h>
#include <malloc.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

enum { RUNS = 11, DECODE_RUNS = 9 };


/* system CPU (ms) and minor page faults of this thread so far */
static void sys_usage(double *sys_ms, double *faults)
{
    struct rusage ru;
    getrusage(RUSAGE_THREAD, &ru);
    *sys_ms = 1e3 * (double)ru.ru_stime.tv_sec + 1e-3 * (double)ru.ru_stime.tv_usec;
    *faults = (double)ru.ru_minflt;
}



/* scene at level 2 into dir; rig: a named rig (sim_rig_named: "opencv46", issue 11's
 * lens distortion on camera and projector) or NULL for the scene's own */
static int render(const char *scene, const char *rig, const char *dir)
{
    sim_scene sc;
    char err[512];
    if (sim_scene_builtin(scene, &sc) != 0 || (rig != NULL && sim_rig_named(rig, &sc) != 0) ||
        sim_scene_prepare(&sc, err, sizeof err) != 0) {
        fprintf(stderr, "bench_measure: scene %s\n", scene);
        return -1;
    }
    sim_optics o;
    sim_optics_level(2, &o);
    sim_export_opts x;
    sim_export_defaults(&x);
    x.photo = false;
    if (sim_export_capture(&sc, &o, &x, dir, NULL, err, sizeof err) != 0) {
        fprintf(stderr, "bench_measure: %s\n", err);
        return -1;
    }
    return 0;
}

enum { S_READ, S_SESSION, S_TRI, S_FILL, S_MARGIN, S_LID, S_METRICS, S_MODEL, S_RECORD, S_REPORT, NS };
static const char *const stage_key[NS] = {"read_ms",  "session_decode_ms", "triangulate_ms",
                                          "fill_ms",  "margin_ms",         "lid_ms",
                                          "metrics_ms", "model_ms",        "record_ms",
                                          "report_ms"};

/* One measurement from the files; fills the stage times. ctx: the device's persistent
 * context (fw/ctx.h), or NULL for the one-shot calls. Returns 0 or -1. */
static int measure_once(const char *dir, fw_ctx *ctx, double *stage, double *total, double *cpu, double *sys,
                        double *faults)
{
    char spec[4200], err[512] = "";
    snprintf(spec, sizeof spec, "replay:%s", dir);
    double s0, f0;
    sys_usage(&s0, &f0);
    double c0 = fw_cpu_ms(), t0 = fw_now_ms();
    hal_device dev;
    const hal_backend *be = NULL;
    if (hal_device_open(spec, &dev, &be, err, sizeof err) != 0) {
        fprintf(stderr, "bench_measure: %s\n", err);
        return -1;
    }
    stage[S_READ] = fw_now_ms() - t0;
    fw_scan s;
    int rc = ctx != NULL ? fw_scan_run_in(ctx, &dev, NULL, &s, err, sizeof err)
                         : fw_scan_run(&dev, NULL, &s, err, sizeof err);
    fw_measurement m;
    memset(&m, 0, sizeof m);
    if (rc == 0) {
        rc = ctx != NULL ? fw_measure_in(ctx, &s, dev.capture, NULL, &m, err, sizeof err)
                         : fw_measure(&s, dev.capture, NULL, &m, err, sizeof err);
        if (rc == 0) {
            double r0 = fw_now_ms();
            char *buf = NULL;
            size_t len = 0;
            FILE *f = open_memstream(&buf, &len);
            rc = f == NULL || fw_report_write_json(&m.report, f) != 0;
            if (f != NULL) {
                fclose(f);
            }
            free(buf);
            stage[S_REPORT] = fw_now_ms() - r0;
        }
        stage[S_SESSION] = s.decode_ms;
        stage[S_TRI] = s.triangulate_ms;
        stage[S_FILL] = m.t_fill;
        stage[S_MARGIN] = m.t_margin;
        stage[S_LID] = m.t_lid;
        stage[S_METRICS] = m.t_metrics;
        stage[S_MODEL] = m.t_model;
        stage[S_RECORD] = m.t_record;
        fw_measurement_free(&m);
        fw_scan_free(&s);
    }
    be->close(&dev);
    *total = fw_now_ms() - t0;
    *cpu = fw_cpu_ms() - c0;
    sys_usage(sys, faults);
    *sys -= s0;
    *faults -= f0;
    if (rc != 0) {
        fprintf(stderr, "bench_measure: %s: %s\n", dir, err[0] ? err : "report failed");
        return -1;
    }
    return 0;
}

/* RUNS measurements; with steady, all in one context after one to warm it (a device's
 * second and later measurements), else each with the one-shot calls. */
static int bench_measure(const char *name, const char *scene, const char *dir, bool steady,
                         const char *rig)
{
    double st[NS][RUNS], tot[RUNS], cpu[RUNS], sys[RUNS], flt[RUNS];
    memset(st, 0, sizeof st);
    fw_ctx *ctx = NULL;
    if (steady) {
        double one[NS], a, b, c, d;
        ctx = fw_ctx_new();
        if (ctx == NULL || measure_once(dir, ctx, one, &a, &b, &c, &d) != 0) {
            fw_ctx_delete(ctx);
            return -1;
        }
    }
    for (int r = 0; r < RUNS; r++) {
        double one[NS] = {0};
        if (measure_once(dir, ctx, one, &tot[r], &cpu[r], &sys[r], &flt[r]) != 0) {
            fw_ctx_delete(ctx);
            return -1;
        }
        for (int k = 0; k < NS; k++) {
            st[k][r] = one[k];
        }
    }
    fw_ctx_delete(ctx);
    printf("{\"bench\": \"%s\", \"scene\": \"%s\", \"rig\": \"%s\", \"median_ms\": %.1f, "
           "\"cpu_ms\": %.1f", name, scene, rig != NULL ? rig : "default",
           bench_median(tot, RUNS), bench_median(cpu, RUNS));
    for (int k = 0; k < NS; k++) {
        printf(", \"%s\": %.2f", stage_key[k], bench_median(st[k], RUNS));
    }
    printf(", \"sys_ms\": %.1f, \"minor_faults\": %.0f, \"runs\": %d, \"target_ms\": 50}\n",
           bench_median(sys, RUNS), bench_median(flt, RUNS), RUNS);
    fflush(stdout);
    return 0;
}

/* Decode + triangulate the capture's frames held in memory (Y16), as `woundscan depth
 * --time` does, and a plain read of the same frames. */
static int bench_decode(const char *dir)
{
    hal_capture *cap = malloc(sizeof *cap);
    char err[512];
    if (cap == NULL || hal_capture_read(dir, cap, err, sizeof err) != 0) {
        fprintf(stderr, "bench_measure: %s\n", cap ? err : "out of memory");
        free(cap);
        return -1;
    }
    int n = cap->nframes, w = cap->width, h = cap->height;
    size_t px = (size_t)w * (size_t)h;
    uint16_t *frames = malloc(px * (size_t)n * sizeof *frames);
    pde_sl_frame *views = calloc((size_t)n, sizeof *views);
    pde_pattern *pats = calloc((size_t)n, sizeof *pats);
    int rc = frames && views && pats ? 0 : -1;
    for (int k = 0; k < n && rc == 0; k++) {
        rc = hal_capture_load_frame(cap, k, frames + px * (size_t)k, err, sizeof err);
        views[k].data = (const uint8_t *)(frames + px * (size_t)k);
        views[k].size = px * 2;
        views[k].width = w;
        views[k].height = h;
        views[k].stride = w * 2;
        views[k].format = PDE_SL_Y16;
        views[k].bit_depth = cap->bit_depth;
        pats[k] = cap->frames[k].pattern;
    }
    pde_sl_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.width = w;
    cfg.height = h;
    cfg.bit_depth = cap->bit_depth;
    cfg.proj_width = cap->rig.projector.width;
    cfg.proj_height = cap->rig.projector.height;
    cfg.patterns = pats;
    cfg.count = n;
    size_t need = 0;
    if (rc == 0) {
        rc = pde_sl_check(&cfg);
        need = pde_sl_workspace_size(&cfg);
    }
    void *work = rc == 0 ? aligned_alloc(64, (need + 63) / 64 * 64) : NULL;
    pde_sl_decoder *dec = malloc(sizeof *dec);
    fw_scan s;
    memset(&s, 0, sizeof s);
    if (rc == 0 && (work == NULL || dec == NULL || fw_scan_alloc(&s, w, h, false) != 0)) {
        rc = -1;
    }
    s.rig = cap->rig;
    s.bit_depth = cap->bit_depth;
    double tot[DECODE_RUNS], dms[DECODE_RUNS], tms[DECODE_RUNS], rd[DECODE_RUNS];
    size_t valid = 0;
    volatile uint64_t sink = 0;
    for (int r = 0; rc == 0 && r < DECODE_RUNS; r++) {
        /* the plain read: every sample of every frame once */
        double t0 = fw_cpu_ms();
        uint64_t sum = 0;
        for (size_t i = 0; i < px * (size_t)n; i++) {
            sum += frames[i];
        }
        sink += sum;
        rd[r] = fw_cpu_ms() - t0;
        t0 = fw_cpu_ms();
        rc = pde_sl_init(dec, &cfg, work, need);
        if (rc == 0) {
            rc = pde_sl_fx_decode(dec, views, pats, n, s.x_q16, s.modulation, s.status);
        }
        double t1 = fw_cpu_ms();
        if (rc == 0) {
            rc = fw_scan_triangulate(&s, dec, 0, err, sizeof err);
        }
        double t2 = fw_cpu_ms();
        dms[r] = t1 - t0;
        tms[r] = t2 - t1;
        tot[r] = t2 - t0;
        valid = s.valid;
    }
    if (rc == 0) {
        double med = bench_median(tot, DECODE_RUNS), dmed = bench_median(dms, DECODE_RUNS);
        double rmed = bench_median(rd, DECODE_RUNS);
        printf("{\"bench\": \"decode_triangulate_1280x800_sim_capture\", \"median_ms\": %.2f, "
               "\"decode_ms\": %.2f, \"triangulate_ms\": %.2f, \"ns_per_pixel_frame\": %.3f, "
               "\"decode_ns_per_pixel_frame\": %.3f, \"plain_read_ms\": %.2f, \"ratio_to_plain_read\": %.1f, "
               "\"frames\": %d, \"valid_fraction\": %.4f, \"runs\": %d, \"target_ms\": 10, \"clock\": \"thread_cpu\"}\n",
               med, dmed, bench_median(tms, DECODE_RUNS), 1e6 * med / ((double)px * n),
               1e6 * dmed / ((double)px * n), rmed, med / rmed, n, (double)valid / (double)px, DECODE_RUNS);
    } else {
        fprintf(stderr, "bench_measure: decode: %s\n", err[0] ? err : pde_strerror(rc));
    }
    (void)sink;
    fw_scan_free(&s);
    free(dec);
    free(work);
    free(frames);
    free(views);
    free(pats);
    hal_capture_free(cap);
    free(cap);
    return rc ? -1 : 0;
}

int main(void)
{
    char dir[64] = "/tmp/bench_measure.XXXXXX";
    if (mkdtemp(dir) == NULL) {
        fprintf(stderr, "bench_measure: cannot make a scratch directory\n");
        return 1;
    }
    /* the default rig (an ideal pinhole), then issue 11's lens distortion on both
     * (rig "opencv46": the target's case; names with the suffix _distorted) */
    static const char *const scenes[] = {"bowl-plane", "limb-ulcer", "bowl-plane", "limb-ulcer"};
    static const char *const rigs[] = {NULL, NULL, "opencv46", "opencv46"};
    enum { NSC = sizeof scenes / sizeof scenes[0] };
    char sub[NSC][128], name[NSC][3][64];
    int rc = 0;
    for (int i = 0; i < NSC; i++) {
        const char *suf = rigs[i] != NULL ? "_distorted" : "";
        snprintf(name[i][0], sizeof name[i][0], "measure_capture_files%s", suf);
        snprintf(name[i][1], sizeof name[i][1], "measure_capture_files_steady%s", suf);
        snprintf(name[i][2], sizeof name[i][2], "measure_capture_files_warm_heap%s", suf);
    }
    for (int i = 0; i < NSC && rc == 0; i++) {
        snprintf(sub[i], sizeof sub[i], "%s/%s-%s", dir, scenes[i], rigs[i] ? rigs[i] : "default");
        rc = render(scenes[i], rigs[i], sub[i]);
        if (rc == 0) {
            rc = bench_measure(name[i][0], scenes[i], sub[i], false, rigs[i]);
        }
        if (rc == 0 && i == 0) {
            rc = bench_decode(sub[i]);
        }
    }
    /* the steady state after the cold runs, whose figures a heap grown by the steady
     * state's buffers would flatter */
    for (int i = 0; i < NSC && rc == 0; i++) {
        rc = bench_measure(name[i][1], scenes[i], sub[i], true, rigs[i]);
    }
    /* The same with the heap kept between runs (no mmap, no trimming), as a device that
     * allocates its workspaces once at start-up would run: the difference is the cost
     * of the fresh pages each stage's per-call allocation faults in. */
    mallopt(M_MMAP_MAX, 0);
    mallopt(M_TRIM_THRESHOLD, INT_MAX);
    for (int i = 0; i < NSC && rc == 0; i++) {
        rc = bench_measure(name[i][2], scenes[i], sub[i], false, rigs[i]);
    }
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0) {
        fprintf(stderr, "bench_measure: could not remove %s\n", dir);
    }
    return rc ? 1 : 0;
}
