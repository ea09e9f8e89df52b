/*
 * Issue 11's captures, per stage, in process and as whole processes, cold and warm.
 *
 * In process (this program, pdecore only): 1280 x 800, 10 bits, frames synthesised
 * here (slscene.h: a plane at 150 mm, 2 DN noise) through the lenses (camera
 * k1 -0.08, k2 0.05, p1 0.0005, p2 -0.0003; projector 0.03, -0.01) on the capture
 * format's example rig, for two sets: "opencv46" (46 frames, of which the decoder reads
 * 26) and the default standard set (18). Stages, thread CPU ms:
 *   tri_init   pde_tri_init (the ray table, the column surfaces)
 *   feed       pde_sl_feed of every frame (a passed-over frame fed without samples)
 *   finish     pde_sl_fx_finish
 *   tri        pde_tri_points_fx
 *   decode_tri feed + finish + tri (the "decode + triangulate, one core")
 *   banded     pde_sl_fx_decode + tri (the frames held in memory)
 * "cold": the first measurement of a fresh process-like state: new (untouched)
 * buffers, the triangulator built, page faults included; "warm": the median of RUNS
 * measurements with the state kept (a device's steady state); "warm_scalar": the same,
 * alternating with them, with the vector kernels off (pde_sl_set_vector: the scalar
 * feed and finish, the reference they match bit for bit). state_bytes_per_px is
 * pde_sl_state_bytes (targets: 12 default, 14 opencv46).
 *
 * Whole process (when build/bin/woundscan and build/bin/woundsim exist, as under
 * make bench): woundsim renders bowl-plane with --rig opencv46 (the same lenses) and
 * --noise 1 for both sets into a scratch directory; `woundscan depth CAPTURE --pfm OUT`
 * runs PROC_RUNS times per capture (CPU = user + sys of the child, and wall), the first
 * run reported as cold, and as often with --threads 2 (the decoder's bands on two
 * cores: its wall time is the scaling figure). When build/bin/opencv_peer exists (tools/opencv_peer.cpp, built
 * when pkg-config finds opencv4), it decodes the same 46 frames by OpenCV's
 * GrayCodePattern::getProjPixel, alternating with woundscan in the same loop, and
 * ratio_to_opencv is woundscan's whole-process CPU median over OpenCV's in-process
 * decode median (issue 11's target: <= 0.10).
 *
 * With set names as arguments (`bench_speed real-gray gray-full standard@48`), only
 * those sets in process (label: the argument; SET@P: every phase pattern's period P),
 * no whole processes.
 *
 * Built a second time against the float pdecore (bench_speed_float, the device's
 * precision) it prints the in-process lines with the suffix _float.
 */
#include "bench.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include "slscene.h"
#include "pdecore/tri.h"

#define W 1280
#define H 800
#define RUNS 9
#define PROC_RUNS 7
#define MAXF 64

#ifdef PDE_REAL_FLOAT
#define SUFFIX "_float"
#else
#define SUFFIX ""
#endif

typedef struct capture {
    scene s;
    pde_pattern pats[MAXF];
    int n;
    pde_sl_frame frames[MAXF];
    uint8_t *buf;
} capture;

static void synthesise(capture *c, const char *set)
{
    scene_rig(&c->s, W, H, 1.0);
    const double kc[5] = {-0.08, 0.05, 0.0005, -0.0003, 0}, kp[5] = {0.03, -0.01, 0, 0, 0};
    memcpy(c->s.cdist, kc, sizeof kc);
    memcpy(c->s.pdist, kp, sizeof kp);
    c->s.continuous = 1;
    c->s.noise = 2;
    scene_truth(&c->s);
    char name[64];
    snprintf(name, sizeof name, "%s", set);
    char *at = strchr(name, '@'); /* SET@P: every phase pattern's period P */
    if (at != NULL) {
        *at = '\0';
    }
    if (pde_pattern_named_set(name, c->s.pw, c->s.ph, c->pats, MAXF, &c->n) != 0) {
        fprintf(stderr, "bench_speed: no set %s\n", set);
        exit(1);
    }
    for (int k = 0; k < c->n && at != NULL; k++) {
        if (c->pats[k].kind == PDE_PATTERN_PHASE) {
            c->pats[k].period = (pde_real)atof(at + 1);
        }
    }
    size_t np = (size_t)W * H, stride = pde_sl_row_bytes(PDE_SL_Y16, W);
    uint16_t *val = malloc(np * 2);
    c->buf = malloc((size_t)c->n * H * stride);
    if (val == NULL || c->buf == NULL) {
        exit(1);
    }
    for (int k = 0; k < c->n; k++) {
        scene_render(&c->s, &c->pats[k], val, (uint64_t)k + 1);
        scene_pack(&c->s, val, PDE_SL_Y16, (int)stride, c->buf + (size_t)k * H * stride, &c->frames[k]);
    }
    free(val);
}

/* the state a process holds: decoder, triangulator, outputs */
typedef struct state {
    pde_sl_config cfg;
    pde_sl_decoder dec;
    pde_tri tri;
    void *sl_work, *tri_work;
    int32_t *x;
    uint16_t *mod;
    uint8_t *st;
    pde_real *X, *Y, *Z, *S;
} state;

enum { S_INIT, S_FEED, S_FINISH, S_TRI, S_DECODE_TRI, S_BANDED, NSTAGE };
static const char *const k_stage[NSTAGE] = {"tri_init", "feed", "finish", "tri", "decode_tri", "banded"};

static void *fresh(size_t bytes)
{
    void *p = aligned_alloc(64, (bytes + 63) / 64 * 64); /* not touched: cold pages */
    if (p == NULL) {
        exit(1);
    }
    return p;
}

static void open_state(state *z, capture *c, double *t_init)
{
    z->cfg = scene_config(&c->s, c->pats, c->n);
    size_t ws = pde_sl_workspace_size(&z->cfg);
    if (ws == 0) {
        fprintf(stderr, "bench_speed: set refused\n");
        exit(1);
    }
    z->sl_work = fresh(ws);
    if (pde_sl_init(&z->dec, &z->cfg, z->sl_work, ws) != 0) {
        exit(1);
    }
    pde_rig rig;
    scene_to_rig(&c->s, &rig);
    size_t tw = pde_tri_workspace_size(&rig);
    z->tri_work = fresh(tw);
    double c0 = fw_cpu_ms();
    if (pde_tri_init(&z->tri, &rig, z->tri_work, tw) != 0) {
        fprintf(stderr, "bench_speed: tri init failed\n");
        exit(1);
    }
    *t_init = fw_cpu_ms() - c0;
    size_t np = (size_t)W * H;
    z->x = fresh(np * 4);
    z->mod = fresh(np * 2);
    z->st = fresh(np);
    z->X = fresh(np * sizeof(pde_real));
    z->Y = fresh(np * sizeof(pde_real));
    z->Z = fresh(np * sizeof(pde_real));
    z->S = fresh(np * sizeof(pde_real));
}

static void close_state(state *z)
{
    void *p[] = {z->sl_work, z->tri_work, z->x, z->mod, z->st, z->X, z->Y, z->Z, z->S};
    for (size_t i = 0; i < sizeof p / sizeof p[0]; i++) {
        free(p[i]);
    }
}

/* one measurement: feed, finish, tri (t[S_FEED..S_DECODE_TRI]) and the banded decode + tri
 * (t[S_BANDED]); returns the valid points */
static size_t measure(state *z, capture *c, double *t)
{
    pde_sl_frame fr[MAXF];
    for (int k = 0; k < c->n; k++) {
        fr[k] = c->frames[k];
        if (!pde_sl_reads(&z->dec, k)) {
            fr[k].data = NULL;
        }
    }
    pde_real kk, fl;
    size_t valid = 0;
    pde_sl_reset(&z->dec);
    double c0 = fw_cpu_ms();
    int err = 0;
    for (int k = 0; k < c->n && !err; k++) {
        err = pde_sl_feed(&z->dec, &fr[k], &c->pats[k]);
    }
    double c1 = fw_cpu_ms();
    err = err ? err : pde_sl_fx_finish(&z->dec, z->x, z->mod, z->st);
    double c2 = fw_cpu_ms();
    pde_sl_sigma_model(&z->dec, PDE_R(2), &kk, &fl);
    pde_tri_points_fx(&z->tri, z->x, z->mod, kk, fl, z->X, z->Y, z->Z, z->S, &valid);
    double c3 = fw_cpu_ms();
    pde_sl_reset(&z->dec);
    err = err ? err : pde_sl_fx_decode(&z->dec, fr, c->pats, c->n, z->x, z->mod, z->st);
    pde_tri_points_fx(&z->tri, z->x, z->mod, kk, fl, z->X, z->Y, z->Z, z->S, &valid);
    double c4 = fw_cpu_ms();
    if (err) {
        fprintf(stderr, "bench_speed: decode returned %d\n", err);
        exit(1);
    }
    t[S_FEED] = c1 - c0;
    t[S_FINISH] = c2 - c1;
    t[S_TRI] = c3 - c2;
    t[S_DECODE_TRI] = c3 - c0;
    t[S_BANDED] = c4 - c3;
    return valid;
}

static void in_process(const char *set, const char *label)
{
    capture c;
    synthesise(&c, set);
    state z;
    double cold[NSTAGE], warm[NSTAGE], scalar[NSTAGE], runs[NSTAGE][RUNS], sruns[NSTAGE][RUNS];
    open_state(&z, &c, &cold[S_INIT]);
    size_t valid = measure(&z, &c, cold);
    for (int r = 0; r < RUNS; r++) {
        /* alternating: the vector kernels, then the scalar path (pde_sl_set_vector) */
        pde_sl_set_vector(&z.dec, true);
        measure(&z, &c, warm);
        pde_sl_set_vector(&z.dec, false);
        measure(&z, &c, scalar);
        for (int s = S_FEED; s < NSTAGE; s++) {
            runs[s][r] = warm[s];
            sruns[s][r] = scalar[s];
        }
    }
    for (int s = S_FEED; s < NSTAGE; s++) {
        warm[s] = bench_median(runs[s], RUNS);
        scalar[s] = bench_median(sruns[s], RUNS);
    }
    warm[S_INIT] = scalar[S_INIT] = 0;
    int reads = 0;
    for (int k = 0; k < c.n; k++) {
        reads += pde_sl_reads(&z.dec, k);
    }
    static const char *const kind[3] = {"cold", "warm", "warm_scalar"};
    for (int w = 0; w < 3; w++) {
        const double *t = w == 2 ? scalar : w ? warm : cold;
        printf("{\"bench\": \"speed_%s_%s%s\", \"frames\": %d, \"frames_read\": %d, "
               "\"state_bytes_per_px\": %d, \"valid\": %zu",
               label, kind[w], SUFFIX, c.n, reads, pde_sl_state_bytes(&z.cfg), valid);
        for (int s = 0; s < NSTAGE; s++) {
            if (w == 0 || s != S_INIT) {
                printf(", \"%s_cpu_ms\": %.3f", k_stage[s], t[s]);
            }
        }
        printf(", \"runs\": %d}\n", w ? RUNS : 1);
    }
    close_state(&z);
    free(c.buf);
    scene_free(&c.s);
}

#ifndef PDE_REAL_FLOAT
/* ---- whole processes --------------------------------------------------------------- */

/* Runs argv to its end with stdout to /dev/null; *cpu (user + sys) and *wall in ms.
 * Returns the exit status (-1: not run). */
static int run_child(char *const argv[], double *cpu, double *wall)
{
    fflush(stdout);
    double t0 = fw_now_ms();
    pid_t pid = fork();
    if (pid < 0) {
        return -1;
    }
    if (pid == 0) {
        if (freopen("/dev/null", "w", stdout) == NULL) {
            _exit(127);
        }
        execv(argv[0], argv);
        _exit(127);
    }
    int status = 0;
    struct rusage ru;
    if (wait4(pid, &status, 0, &ru) != pid) {
        return -1;
    }
    *wall = fw_now_ms() - t0;
    *cpu = 1e3 * ((double)ru.ru_utime.tv_sec + (double)ru.ru_stime.tv_sec) +
           1e-3 * ((double)ru.ru_utime.tv_usec + (double)ru.ru_stime.tv_usec);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

static int render(const char *dir, const char *set)
{
    char *argv[] = {"build/bin/woundsim", "render", "--scene", "bowl-plane", "--patterns", (char *)set,
                    "--rig", "opencv46", "--noise", "1", "--out", (char *)dir, "--no-photo",
                    "--quiet", NULL};
    double cpu, wall;
    return run_child(argv, &cpu, &wall);
}

static void whole_process(void)
{
    if (access("build/bin/woundscan", X_OK) != 0 || access("build/bin/woundsim", X_OK) != 0) {
        printf("{\"bench\": \"speed_whole_process\", \"skipped\": \"build/bin/woundscan or woundsim missing\"}\n");
        return;
    }
    char root[] = "/tmp/bench_speed.XXXXXX";
    if (mkdtemp(root) == NULL) {
        return;
    }
    static const char *const sets[2] = {"opencv46", "standard"};
    char cap[2][64], out[80];
    snprintf(out, sizeof out, "%s/z.pfm", root);
    for (int i = 0; i < 2; i++) {
        snprintf(cap[i], sizeof cap[i], "%s/%s", root, sets[i]);
        if (render(cap[i], sets[i]) != 0) {
            fprintf(stderr, "bench_speed: woundsim render %s failed\n", sets[i]);
            return;
        }
    }
    const bool peer = access("build/bin/opencv_peer", X_OK) == 0;
    double ws[2][PROC_RUNS], ww[2][PROC_RUNS], oc[PROC_RUNS], ow[PROC_RUNS], ocv[PROC_RUNS];
    double ts[2][PROC_RUNS], tw[2][PROC_RUNS];
    double cold[2][2];
    for (int r = 0; r < PROC_RUNS; r++) {
        for (int i = 0; i < 2; i++) {
            char *argv[] = {"build/bin/woundscan", "depth", cap[i], "--pfm", out, NULL};
            char *argv2[] = {"build/bin/woundscan", "depth", cap[i], "--pfm", out, "--threads", "2", NULL};
            if (run_child(argv, &ws[i][r], &ww[i][r]) != 0 || run_child(argv2, &ts[i][r], &tw[i][r]) != 0) {
                fprintf(stderr, "bench_speed: woundscan depth %s failed\n", cap[i]);
                return;
            }
            if (r == 0) {
                cold[i][0] = ws[i][r];
                cold[i][1] = ww[i][r];
            }
        }
        if (peer) {
            /* the peer prints its in-process decode time (CPU ms) on stderr's last line */
            char res[80];
            snprintf(res, sizeof res, "%s/peer.txt", root);
            char *argv[] = {"build/bin/opencv_peer", cap[0], res, NULL};
            FILE *f = NULL;
            if (run_child(argv, &oc[r], &ow[r]) != 0 || (f = fopen(res, "r")) == NULL ||
                fscanf(f, "%lf", &ocv[r]) != 1) {
                fprintf(stderr, "bench_speed: opencv_peer failed\n");
                if (f != NULL) {
                    fclose(f);
                }
                return;
            }
            fclose(f);
        }
    }
    double la[3] = {0, 0, 0};
    if (getloadavg(la, 3) < 1) {
        la[0] = -1;
    }
    double wsm[2], wwm[2];
    for (int i = 0; i < 2; i++) {
        wsm[i] = bench_median(ws[i], PROC_RUNS);
        wwm[i] = bench_median(ww[i], PROC_RUNS);
        printf("{\"bench\": \"speed_whole_process_%s\", \"command\": \"woundscan depth CAPTURE --pfm OUT\", "
               "\"cpu_median_ms\": %.1f, \"wall_median_ms\": %.1f, \"cold_cpu_ms\": %.1f, "
               "\"cold_wall_ms\": %.1f, \"threads2_cpu_median_ms\": %.1f, \"threads2_wall_median_ms\": %.1f, "
               "\"runs\": %d, \"load\": %.2f",
               sets[i], wsm[i], wwm[i], cold[i][0], cold[i][1], bench_median(ts[i], PROC_RUNS),
               bench_median(tw[i], PROC_RUNS), PROC_RUNS, la[0]);
        if (peer && i == 0) {
            double decode = bench_median(ocv, PROC_RUNS);
            printf(", \"opencv_decode_cpu_median_ms\": %.1f, \"opencv_process_cpu_median_ms\": %.1f, "
                   "\"ratio_to_opencv\": %.3f",
                   decode, bench_median(oc, PROC_RUNS), wsm[0] / decode);
        }
        printf("}\n");
    }
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", root);
    if (system(cmd) != 0) {
        fprintf(stderr, "bench_speed: could not remove %s\n", root);
    }
}
#endif

int main(int argc, char **argv)
{
    if (argc > 1) {
        /* named sets only (pattern.h), in process: e.g. the finish's layouts */
        for (int i = 1; i < argc; i++) {
            in_process(argv[i], argv[i]);
        }
        return 0;
    }
    in_process("opencv46", "opencv46_distorted");
    in_process("standard", "standard_distorted");
#ifndef PDE_REAL_FLOAT
    whole_process();
#endif
    return 0;
}
