/*
 * Decode + triangulate a 1280 x 800 capture of the standard set (18 frames, 10 bits in
 * 16-bit words), frames synthesised here in memory (a plane at 150 mm seen through the
 * capture format's example rig, 2 DN of noise). One JSON line per measurement, the
 * median of RUNS runs on one core:
 *   decode_triangulate_1280x800            pde_sl_fx_decode (banded) + pde_tri_points_fx
 *   decode_triangulate_1280x800_streaming  18 x pde_sl_feed, pde_sl_fx_finish, tri
 *   decode_triangulate_1280x800_distorted  the same rig with lens distortion on both
 *   tri_init_1280x800_distorted            pde_tri_init for that rig: first call, median
 *   decode_1280x800_<format>               decode only, per pixel format
 *   decode_1280x800_real_reference         the pde_real finish (pde_atan2 per pixel)
 *   plain_read_1280x800x18                 summing the frames' 16-bit words
 * decode_ms is the decoder's part of median_ms (each a median on its own), feed_ms the
 * 18 pde_sl_feed of the streaming line (0 elsewhere), triangulate_ms the rest.
 * ratio_to_plain_read is the time over the plain read of the same frames; ns_per_pixel_frame
 * is the time over width x height x frames; vs_opencv is docs/design.md's 13.9 ns per pixel per
 * image for OpenCV's Gray-code getProjPixel over ns_per_pixel_frame. cpu_median_ms is the
 * median of the thread's CPU time, which a machine shared with other jobs inflates less.
 *
 * Built a second time with -DPDE_REAL_FLOAT against the float pdecore (the device's
 * precision; build/bench/bench_decode_float), it prints the three decode + triangulate
 * lines again with the suffix _float: the decoder is integer and the same, the
 * triangulation writes float X, Y, Z, sigma (half the bytes of the double build's).
 */
#include "bench.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "slscene.h"
#include "pdecore/tri.h"

#define W 1280
#define H 800
#define RUNS 11


/* the thread's own CPU time: on a shared machine, the wall clock also counts the time
 * other processes had the core */



typedef struct capture {
    scene s;
    pde_pattern pats[32];
    int n;
    pde_sl_frame frames[32];
    uint8_t *buf;
} capture;

static void synthesise(capture *c, int distort, pde_sl_pixfmt fmt, int bits)
{
    scene_rig(&c->s, W, H, 1.0);
    if (distort) {
        scene_distort(&c->s);
    }
    c->s.continuous = 1;
    c->s.noise = 2;
    c->s.bits = bits;
    if (bits == 8) {
        c->s.albedo /= 4;
        c->s.black /= 4;
        c->s.ambient /= 4;
    }
    scene_truth(&c->s);
    pde_pattern_standard_set(1024, c->pats, 32, &c->n);
    size_t np = (size_t)W * H, stride = pde_sl_row_bytes(fmt, W);
    uint16_t *val = malloc(np * 2);
    c->buf = malloc((size_t)c->n * H * stride);
    for (int k = 0; k < c->n; k++) {
        scene_render(&c->s, &c->pats[k], val, (uint64_t)k + 1);
        scene_pack(&c->s, val, fmt, (int)stride, c->buf + (size_t)k * H * stride, &c->frames[k]);
    }
    free(val);
}

static void release(capture *c)
{
    free(c->buf);
    scene_free(&c->s);
}

typedef struct pipeline {
    pde_sl_decoder dec;
    void *sl_work, *tri_work;
    pde_tri tri;
    int32_t *x;
    uint16_t *mod;
    uint8_t *st;
    pde_real *X, *Y, *Z, *S, *xr;
    pde_real k, floor_px;
} pipeline;

static void setup(pipeline *p, capture *c)
{
    pde_sl_config cfg = scene_config(&c->s, c->pats, c->n);
    size_t ws;
    ws = pde_sl_workspace_size(&cfg);
    if (ws == 0) {
        fprintf(stderr, "bench_decode: bad config\n");
        exit(1);
    }
    p->sl_work = aligned_alloc(64, (ws + 63) / 64 * 64);
    pde_sl_init(&p->dec, &cfg, p->sl_work, ws);
    pde_rig rig;
    scene_to_rig(&c->s, &rig);
    ws = pde_tri_workspace_size(&rig);
    p->tri_work = aligned_alloc(64, (ws + 63) / 64 * 64);
    if (pde_tri_init(&p->tri, &rig, p->tri_work, ws) != 0) {
        fprintf(stderr, "bench_decode: tri init failed\n");
        exit(1);
    }
    size_t np = (size_t)W * H;
    p->x = malloc(np * 4);
    p->mod = malloc(np * 2);
    p->st = malloc(np);
    p->X = malloc(np * sizeof(pde_real));
    p->Y = malloc(np * sizeof(pde_real));
    p->Z = malloc(np * sizeof(pde_real));
    p->S = malloc(np * sizeof(pde_real));
    p->xr = malloc(np * sizeof(pde_real));
    pde_sl_sigma_model(&p->dec, PDE_R(2), &p->k, &p->floor_px);
    /* touch every output once so that the runs do not time page faults */
    memset(p->x, 0, np * 4);
    memset(p->X, 0, np * sizeof(pde_real));
    memset(p->Y, 0, np * sizeof(pde_real));
    memset(p->Z, 0, np * sizeof(pde_real));
    memset(p->S, 0, np * sizeof(pde_real));
    memset(p->xr, 0, np * sizeof(pde_real));
}

static void teardown(pipeline *p)
{
    free(p->sl_work);
    free(p->tri_work);
    free(p->x);
    free(p->mod);
    free(p->st);
    free(p->X);
    free(p->Y);
    free(p->Z);
    free(p->S);
    free(p->xr);
}

enum { MODE_BANDED, MODE_STREAMING, MODE_DECODE_ONLY, MODE_REAL };

/* one run; returns the total ms and the decode part in *dec_ms (of which the feed in
 * *feed_ms when streaming), the CPU time in *cpu */
static double run(pipeline *p, capture *c, int mode, double *dec_ms, double *feed_ms,
                  size_t *valid, double *cpu)
{
    double c0 = fw_cpu_ms();
    double t0 = fw_now_ms();
    pde_sl_reset(&p->dec);
    int err;
    if (mode == MODE_BANDED || mode == MODE_DECODE_ONLY) {
        err = pde_sl_fx_decode(&p->dec, c->frames, c->pats, c->n, p->x, p->mod, p->st);
    } else {
        err = 0;
        for (int k = 0; k < c->n && !err; k++) {
            err = pde_sl_feed(&p->dec, &c->frames[k], &c->pats[k]);
        }
        *feed_ms = fw_now_ms() - t0;
        if (!err) {
            err = mode == MODE_REAL ? pde_sl_finish(&p->dec, p->xr, NULL, p->st)
                                    : pde_sl_fx_finish(&p->dec, p->x, p->mod, p->st);
        }
    }
    double t1 = fw_now_ms();
    if (err) {
        fprintf(stderr, "bench_decode: decode returned %d\n", err);
        exit(1);
    }
    *valid = p->dec.counts[PDE_SL_VALID];
    if (mode == MODE_BANDED || mode == MODE_STREAMING) {
        pde_tri_points_fx(&p->tri, p->x, p->mod, p->k, p->floor_px, p->X, p->Y, p->Z, p->S, valid);
    }
    double t2 = fw_now_ms();
    *cpu = fw_cpu_ms() - c0;
    *dec_ms = t1 - t0;
    return t2 - t0;
}

static double plain_read(const capture *c)
{
    double t[RUNS];
    volatile uint64_t sink = 0;
    const size_t words = pde_sl_row_bytes(c->frames[0].format, W) * H / 2;
    for (int r = 0; r < RUNS; r++) {
        double t0 = fw_now_ms();
        uint64_t acc = 0;
        for (int k = 0; k < c->n; k++) {
            const uint16_t *q = (const uint16_t *)(const void *)c->frames[k].data;
            for (size_t i = 0; i < words; i++) {
                acc += q[i];
            }
        }
        sink += acc;
        t[r] = fw_now_ms() - t0;
    }
    (void)sink;
    return bench_median(t, RUNS);
}

static void report(const char *name, pipeline *p, capture *c, int mode, double read_ms)
{
    double tot[RUNS], dec[RUNS], feed[RUNS] = {0}, cpu[RUNS];
    size_t valid = 0;
    run(p, c, mode, &dec[0], &feed[0], &valid, &cpu[0]); /* warm-up */
    for (int r = 0; r < RUNS; r++) {
        tot[r] = run(p, c, mode, &dec[r], &feed[r], &valid, &cpu[r]);
    }
    double mt = bench_median(tot, RUNS), md = bench_median(dec, RUNS), mc = bench_median(cpu, RUNS);
    double mf = bench_median(feed, RUNS);
    double npf = mt * 1e6 / ((double)W * H * c->n);
    printf("{\"bench\": \"%s\", \"median_ms\": %.3f, \"ns_per_pixel_frame\": %.4f, "
           "\"ratio_to_plain_read\": %.2f, \"decode_ms\": %.3f, \"feed_ms\": %.3f, \"triangulate_ms\": %.3f, "
           "\"min_ms\": %.3f, \"cpu_median_ms\": %.3f, \"runs\": %d, \"frames\": %d, "
           "\"valid_fraction\": %.4f, \"state_bytes_per_pixel\": %d, \"vs_opencv\": %.1f}\n",
           name, mt, npf, mt / read_ms, md, mf, mt - md, tot[0], mc, RUNS, c->n,
           (double)valid / ((double)W * H), pde_sl_state_bytes(&(pde_sl_config){
               .width = W, .height = H, .bit_depth = c->s.bits, .proj_width = 1024,
               .proj_height = 768, .patterns = c->pats, .count = c->n}),
           13.9 / npf);
    fflush(stdout);
}

/* pde_tri_init for the capture's rig: the first call into fresh memory (its page
 * faults included, as a one-shot process pays them), then the median of RUNS calls */
static void report_tri_init(const char *name, const capture *c)
{
    pde_rig rig;
    scene_to_rig(&c->s, &rig);
    size_t ws;
    ws = pde_tri_workspace_size(&rig);
    void *work = aligned_alloc(64, (ws + 63) / 64 * 64);
    pde_tri tri;
    double t[RUNS];
    double t0 = fw_now_ms();
    int err = pde_tri_init(&tri, &rig, work, ws);
    double first = fw_now_ms() - t0;
    for (int r = 0; r < RUNS && !err; r++) {
        t0 = fw_now_ms();
        err = pde_tri_init(&tri, &rig, work, ws);
        t[r] = fw_now_ms() - t0;
    }
    if (err) {
        fprintf(stderr, "bench_decode: tri init failed (%d)\n", err);
        exit(1);
    }
    printf("{\"bench\": \"%s\", \"median_ms\": %.3f, \"first_ms\": %.3f, \"workspace_bytes\": %zu, "
           "\"rays_solved_one_by_one\": %zu, \"runs\": %d}\n",
           name, bench_median(t, RUNS), first, ws, tri.ray_fallback_px, RUNS);
    fflush(stdout);
    free(work);
}

#ifdef PDE_REAL_FLOAT
#define SUFFIX "_float"
#else
#define SUFFIX ""
#endif

int main(void)
{
    capture c;
    pipeline p;
    synthesise(&c, 0, PDE_SL_Y16, 10);
    double read_ms = plain_read(&c);
    setup(&p, &c);
    report("decode_triangulate_1280x800" SUFFIX, &p, &c, MODE_BANDED, read_ms);
    report("decode_triangulate_1280x800_streaming" SUFFIX, &p, &c, MODE_STREAMING, read_ms);
#ifndef PDE_REAL_FLOAT
    report("decode_1280x800_y16", &p, &c, MODE_DECODE_ONLY, read_ms);
    report("decode_1280x800_real_reference", &p, &c, MODE_REAL, read_ms);
    printf("{\"bench\": \"plain_read_1280x800x18\", \"median_ms\": %.3f, \"ns_per_pixel_frame\": "
           "%.4f, \"ratio_to_plain_read\": 1.00}\n", read_ms, read_ms * 1e6 / ((double)W * H * c.n));
#endif
    teardown(&p);
    release(&c);

    synthesise(&c, 1, PDE_SL_Y16, 10);
    setup(&p, &c);
    report("decode_triangulate_1280x800_distorted" SUFFIX, &p, &c, MODE_BANDED, read_ms);
    report_tri_init("tri_init_1280x800_distorted" SUFFIX, &c);
    teardown(&p);
    release(&c);
#ifdef PDE_REAL_FLOAT
    return 0;
#endif

    static const struct { pde_sl_pixfmt f; int bits; const char *name; } fmts[] = {
        {PDE_SL_Y8, 8, "decode_1280x800_y8"}, {PDE_SL_Y10P, 10, "decode_1280x800_raw10"}};
    for (int k = 0; k < 2; k++) {
        synthesise(&c, 0, fmts[k].f, fmts[k].bits);
        setup(&p, &c);
        report(fmts[k].name, &p, &c, MODE_DECODE_ONLY, read_ms);
        teardown(&p);
        release(&c);
    }
    return 0;
}
