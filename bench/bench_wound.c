/* Timing of pdecore/wound and pdecore/record at the device's resolution: a 1280 x 800
 * camera (f = 1400 px) 150 mm from skin, a 30 x 20 mm bowl-shaped wound 4 mm deep.
 * Prints one JSON line per stage: the median of repeated runs, one core. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "pdecore/record.h"
#include "pdecore/wound.h"

enum { W = 1280, H = 800, REPS = 15 };
static const double F = 1400, CX = 639.5, CY = 399.5, Z0 = 150;
static const double RA = 15, RB = 10, DEPTH = 4; /* the bowl: an elliptic paraboloid */

static double now_ms(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return 1e3 * (double)t.tv_sec + 1e-6 * (double)t.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void report(const char *name, double *ms, int n, const char *extra)
{
    qsort(ms, (size_t)n, sizeof(double), cmp);
    printf("{\"bench\": \"%s\", \"median_ms\": %.3f, \"min_ms\": %.3f, \"runs\": %d%s}\n", name,
           ms[n / 2], ms[0], n, extra);
}

/* depth below the skin plane Z0 of the paraboloid bowl at (x, y) mm */
static double bowl(double x, double y)
{
    double r = (x / RA) * (x / RA) + (y / RB) * (y / RB);
    return r < 1 ? DEPTH * (1 - r) : 0;
}

int main(void)
{
    size_t npx = (size_t)W * H;
    pde_real *bed = malloc(3 * npx * sizeof(pde_real)), *lid = malloc(3 * npx * sizeof(pde_real));
    pde_real *sig = malloc(npx * sizeof(pde_real)), *white = malloc(npx * sizeof(pde_real));
    for (int j = 0; j < H; j++) {
        for (int i = 0; i < W; i++) {
            double dx = (i - CX) / F, dy = (j - CY) / F;
            /* the ray's depth on the bowl: fixed point on z = Z0 + bowl(z dx, z dy) */
            double z = Z0;
            for (int it = 0; it < 30; it++) {
                z = Z0 + bowl(z * dx, z * dy);
            }
            size_t o = (size_t)j * W + (size_t)i;
            double zz[2] = {Z0, z};
            pde_real *g[2] = {lid, bed};
            for (int s = 0; s < 2; s++) {
                g[s][3 * o] = (pde_real)(zz[s] * dx);
                g[s][3 * o + 1] = (pde_real)(zz[s] * dy);
                g[s][3 * o + 2] = (pde_real)zz[s];
            }
            sig[o] = (pde_real)0.05;
            white[o] = (pde_real)(bowl(Z0 * dx, Z0 * dy) > 0 ? 400 : 700);
        }
    }
    /* a traced outline of 800 vertices */
    enum { N = 800 };
    static pde_real poly[2 * N];
    for (int k = 0; k < N; k++) {
        double ph = 2 * M_PI * k / N;
        poly[2 * k] = (pde_real)(F * RA * cos(ph) / Z0 + CX);
        poly[2 * k + 1] = (pde_real)(F * RB * sin(ph) / Z0 + CY);
    }
    pde_wound_input in;
    memset(&in, 0, sizeof(in));
    in.bed = pde_wound_surface_xyz(bed, W, H);
    in.lid = pde_wound_surface_xyz(lid, W, H);
    in.bed_sigma = (pde_cview){sig, W, H, W};
    in.margin_xy = poly;
    in.margin_n = N;
    in.margin_sd_mm = (pde_real)0.2;
    size_t sz = pde_wound_workspace_size(&in);
    if (sz == 0) {
        fprintf(stderr, "bench_wound: bad input\n");
        return 1;
    }
    void *work = malloc(sz);
    double ms[REPS];
    pde_wound_metrics m;
    char extra[256];
    for (int r = 0; r < REPS; r++) {
        double t0 = now_ms();
        if (pde_wound_measure(&in, work, sz, &m) != 0) {
            fprintf(stderr, "bench_wound: measure failed\n");
            return 1;
        }
        ms[r] = now_ms() - t0;
    }
    double vtrue = M_PI * RA * RB * DEPTH / 2;
    snprintf(extra, sizeof(extra), ", \"pixels_in_margin\": %.0f, \"workspace_bytes\": %zu, "
             "\"area_mm2\": %.3f, \"area_true\": %.3f, \"volume_mm3\": %.3f, \"volume_true\": %.3f",
             (double)m.coverage_px, sz, (double)m.value.area_mm2, M_PI * RA * RB, (double)m.value.volume_mm3, vtrue);
    report("wound_measure", ms, REPS, extra);

    for (int r = 0; r < REPS; r++) {
        double t0 = now_ms();
        (void)pde_wound_margin_check(poly, N, W, H, NULL);
        ms[r] = now_ms() - t0;
    }
    report("wound_margin_check_800", ms, REPS, "");

    pde_wound_auto_params ap;
    memset(&ap, 0, sizeof(ap));
    ap.aim_x = (pde_real)CX;
    ap.aim_y = (pde_real)CY;
    ap.window_half_px = 200;
    size_t asz = pde_wound_auto_workspace_size(&ap);
    void *awork = malloc(asz);
    static pde_real axy[2 * 8192];
    int an = 0;
    pde_cview wv = {white, W, H, W};
    for (int r = 0; r < REPS; r++) {
        double t0 = now_ms();
        if (pde_wound_auto_margin(&in.bed, &wv, &ap, axy, 8192, &an, NULL, awork, asz) != 0) {
            fprintf(stderr, "bench_wound: auto margin failed\n");
            return 1;
        }
        ms[r] = now_ms() - t0;
    }
    snprintf(extra, sizeof(extra), ", \"window_px\": 401, \"vertices\": %d, \"workspace_bytes\": %zu", an, asz);
    report("wound_auto_margin", ms, REPS, extra);

    /* record of a bed and a lid patch, 10 modes each */
    static pde_real coef[2 * PDE_RECORD_PATCH_COEFS(10)];
    pde_record rec;
    memset(&rec, 0, sizeof(rec));
    rec.n_patches = 2;
    for (int k = 0; k < 2; k++) {
        pde_real *c = coef + k * PDE_RECORD_PATCH_COEFS(10);
        for (int i = 0; i < PDE_RECORD_PATCH_COEFS(10); i++) {
            int mode = i < 12 ? 0 : 1 + (i - 12) / 24;
            c[i] = (pde_real)(8.0 / pow(mode + 1.0, 1.5) * sin(0.37 * i + k));
        }
        c[2] = (pde_real)150;
        rec.patch[k] = (pde_record_patch){10, 0, 1u, (pde_real)1, (pde_real)(1.0 / 3), (pde_real)(2.0 / 3), c};
    }
    pde_record_set_metrics(&rec, &m);
    static uint8_t buf[4096];
    static pde_real back[2 * PDE_RECORD_PATCH_COEFS(10)];
    size_t len = 0;
    double ms2[REPS];
    for (int r = 0; r < REPS; r++) {
        double t0 = now_ms();
        (void)pde_record_encode(&rec, buf, sizeof(buf), &len);
        double t1 = now_ms();
        pde_record d;
        (void)pde_record_decode(buf, len, &d, back, sizeof(back) / sizeof(back[0]), NULL);
        ms[r] = t1 - t0;
        ms2[r] = now_ms() - t1;
    }
    snprintf(extra, sizeof(extra), ", \"bytes\": %zu", len);
    report("record_encode_2x10", ms, REPS, extra);
    report("record_decode_2x10", ms2, REPS, extra);
    free(bed);
    free(lid);
    free(sig);
    free(white);
    free(work);
    free(awork);
    return 0;
}
