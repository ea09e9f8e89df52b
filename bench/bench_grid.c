/* Benchmark of pdecore/grid (a report, not a test): the wound lid (biharmonic inpainting
 * over a wound region of a 1280 x 800 depth map, clamped by 3 known rings, OUTSIDE
 * beyond), hole filling of small invalid patches (harmonic and biharmonic), smoothing.
 * JSON lines with medians of several runs, host double pdecore, one core. The workspace
 * is allocated once and reused, as the firmware does. */
#define _POSIX_C_SOURCE 200809L
#include "bench.h"
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "pdecore/grid.h"

enum { W = 1280, H = 800, RUNS = 7 };




/* skin: a limb of radius 45 mm seen from 150 mm, 0.1 mm per pixel; z in mm */
static double skin_z(int x, int y)
{
    double u = (x - W / 2) * 0.1, v = (y - H / 2) * 0.1;
    double r = 45.0;
    return 150.0 - sqrt(r * r - (u * 0.6) * (u * 0.6)) + 0.002 * v * v;
}

/* a non-convex wound outline of radius a (pixels) */
static int wound_in(int x, int y, double a)
{
    double dx = (x - W / 2 + 17) / a, dy = (y - H / 2 - 9) / (0.75 * a);
    double r = sqrt(dx * dx + dy * dy), t = atan2(dy, dx);
    return r < 1.0 + 0.15 * cos(3 * t) + 0.06 * sin(7 * t);
}

static void lid_labels(uint8_t *lab, double a, int rings)
{
    memset(lab, PDE_GRID_OUTSIDE, (size_t)W * H);
    for (int y = 0; y < H; y++) {
        for (int x = 0; x < W; x++) {
            if (wound_in(x, y, a)) {
                lab[y * W + x] = PDE_GRID_UNKNOWN;
                for (int b = -rings; b <= rings; b++) {
                    for (int c = -rings; c <= rings; c++) {
                        int xx = x + c, yy = y + b;
                        if (xx >= 0 && xx < W && yy >= 0 && yy < H &&
                            lab[yy * W + xx] == PDE_GRID_OUTSIDE && !wound_in(xx, yy, a)) {
                            lab[yy * W + xx] = PDE_GRID_KNOWN;
                        }
                    }
                }
            }
        }
    }
}

static void fill_depth(pde_real *z, const uint8_t *lab)
{
    for (int y = 0; y < H; y++) {
        for (int x = 0; x < W; x++) {
            size_t i = (size_t)y * W + (size_t)x;
            /* the bed: 3 mm below the skin inside the wound (what the lid replaces) */
            z[i] = (pde_real)(skin_z(x, y) + (lab[i] == PDE_GRID_UNKNOWN ? 3.0 : 0.0));
        }
    }
}

static void bench_inpaint(const char *name, int op, uint8_t *lab, pde_real *z, pde_real *z0,
                          double extra_a)
{
    pde_grid g = { z, W, H, W, 1, lab, W };
    pde_grid_inpaint_params p;
    p = (pde_grid_inpaint_params){.op = op};
    size_t bytes = pde_grid_inpaint_workspace_size(&g, &p);
    if (bytes == 0) {
        printf("{\"bench\": \"%s\", \"error\": \"workspace query\"}\n", name);
        return;
    }
    void *ws = malloc(bytes);
    double t[RUNS], ts[RUNS];
    pde_grid_report rep;
    int err = 0;
    /* setup alone: a tolerance that is met at once */
    pde_grid_inpaint_params ps = p;
    ps.tol = (pde_real)1e30;
    for (int k = 0; k < RUNS; k++) {
        memcpy(z, z0, sizeof(pde_real) * W * H);
        double a = fw_now_ms();
        pde_grid_report r0;
        pde_grid_inpaint(&g, &ps, ws, bytes, &r0);
        ts[k] = fw_now_ms() - a;
    }
    for (int k = 0; k < RUNS; k++) {
        memcpy(z, z0, sizeof(pde_real) * W * H);
        double a = fw_now_ms();
        err = pde_grid_inpaint(&g, &p, ws, bytes, &rep);
        t[k] = fw_now_ms() - a;
    }
    /* the lid's error against the skin it replaces */
    double worst = 0;
    if (extra_a > 0) {
        for (int y = 0; y < H; y++) {
            for (int x = 0; x < W; x++) {
                if (lab[y * W + x] == PDE_GRID_UNKNOWN) {
                    double e = fabs((double)z[y * W + x] - skin_z(x, y));
                    worst = e > worst ? e : worst;
                }
            }
        }
    }
    double m = bench_median(t, RUNS), msu = bench_median(ts, RUNS);
    printf("{\"bench\": \"%s\", \"op\": \"%s\", \"grid\": \"%dx%d\", \"unknowns\": %d, "
           "\"levels\": %d, \"cycles\": %d, \"rate_per_cycle\": %.3f, \"rel_residual\": %.2e, "
           "\"status\": %d, \"median_ms\": %.2f, \"setup_ms\": %.2f, \"ns_per_unknown\": %.1f, "
           "\"ns_per_unknown_per_cycle\": %.1f, \"workspace_bytes\": %zu, \"workspace_used\": %zu",
           name, op == PDE_GRID_HARMONIC ? "harmonic" : "biharmonic", W, H, rep.n_unknown,
           rep.levels, rep.cycles, (double)rep.rate, (double)rep.rel_residual, err, m, msu,
           m * 1e6 / rep.n_unknown, (m - msu) * 1e6 / rep.n_unknown / (rep.cycles > 0 ? rep.cycles : 1),
           bytes, rep.work_used);
    if (extra_a > 0) {
        printf(", \"lid_max_error_mm\": %.4f", worst);
    }
    printf(", \"runs\": %d}\n", RUNS);
    free(ws);
}

static void bench_smooth(pde_real *z, uint8_t *lab)
{
    /* smoothing 10 steps over the wound region of the 200k lid, float and Q16.16 */
    pde_grid g = { z, W, H, W, 1, lab, W };
    size_t b = pde_grid_smooth_workspace_size(W);
    void *ws = malloc(b);
    int n = 0;
    for (int i = 0; i < W * H; i++) {
        n += lab[i] == PDE_GRID_UNKNOWN;
    }
    double t[RUNS];
    for (int k = 0; k < RUNS; k++) {
        double a = fw_now_ms();
        pde_grid_smooth(&g, PDE_GRID_BIHARMONIC, (pde_real)0.5, 10, ws, b);
        t[k] = fw_now_ms() - a;
    }
    double m = bench_median(t, RUNS);
    printf("{\"bench\": \"grid_smooth_biharmonic\", \"type\": \"double\", \"samples\": %d, "
           "\"steps\": 10, \"median_ms\": %.2f, \"ns_per_sample_step\": %.2f, \"runs\": %d}\n",
           n, m, m * 1e6 / n / 10, RUNS);
    free(ws);
    int32_t *q = malloc(sizeof(int32_t) * W * H);
    for (int i = 0; i < W * H; i++) {
        q[i] = pde_grid_to_fx(z[i] - (pde_real)100);
    }
    pde_grid_fx gq = { q, W, H, W, 1, lab, W };
    b = pde_grid_smooth_fx_workspace_size(W);
    ws = malloc(b);
    for (int k = 0; k < RUNS; k++) {
        double a = fw_now_ms();
        pde_grid_smooth_fx(&gq, PDE_GRID_BIHARMONIC, 32768, 10, ws, b);
        t[k] = fw_now_ms() - a;
    }
    m = bench_median(t, RUNS);
    printf("{\"bench\": \"grid_smooth_biharmonic\", \"type\": \"q16.16\", \"samples\": %d, "
           "\"steps\": 10, \"median_ms\": %.2f, \"ns_per_sample_step\": %.2f, \"runs\": %d}\n",
           n, m, m * 1e6 / n / 10, RUNS);
    free(ws);
    free(q);
}

int main(void)
{
    pde_real *z = malloc(sizeof(pde_real) * W * H), *z0 = malloc(sizeof(pde_real) * W * H);
    uint8_t *lab = malloc((size_t)W * H);
    if (z == NULL || z0 == NULL || lab == NULL) {
        return 1;
    }
    /* the lid at three wound sizes: about 20k, 80k and 200k unknowns */
    const double radius[3] = { 90.0, 180.0, 284.0 };
    for (int k = 0; k < 3; k++) {
        lid_labels(lab, radius[k], 3);
        fill_depth(z0, lab);
        memcpy(z, z0, sizeof(pde_real) * W * H);
        bench_inpaint("grid_inpaint_biharmonic", PDE_GRID_BIHARMONIC, lab, z, z0, radius[k]);
    }
    /* the same 200k region, harmonic (a flat lid) */
    bench_inpaint("grid_inpaint_harmonic", PDE_GRID_HARMONIC, lab, z, z0, 0);
    bench_smooth(z0, lab);
    /* hole filling: about 2% of a full depth map invalid in small patches (1-30 px) */
    uint32_t seed = 1;
    for (int i = 0; i < W * H; i++) {
        lab[i] = PDE_GRID_KNOWN;
        z0[i] = (pde_real)skin_z(i % W, i / W);
    }
    for (int h = 0; h < 1800; h++) {
        seed = seed * 1664525u + 1013904223u;
        int cx = (int)(seed % W);
        seed = seed * 1664525u + 1013904223u;
        int cy = (int)(seed % H);
        seed = seed * 1664525u + 1013904223u;
        int r = 1 + (int)(seed % 3);
        for (int b = -r; b <= r; b++) {
            for (int a = -r; a <= r; a++) {
                int x = cx + a, y = cy + b;
                if (x >= 0 && x < W && y >= 0 && y < H && a * a + b * b <= r * r) {
                    lab[y * W + x] = PDE_GRID_UNKNOWN;
                }
            }
        }
    }
    bench_inpaint("grid_fill_holes_harmonic", PDE_GRID_HARMONIC, lab, z, z0, 0);
    bench_inpaint("grid_fill_holes_biharmonic", PDE_GRID_BIHARMONIC, lab, z, z0, 0);
    free(z);
    free(z0);
    free(lab);
    return 0;
}
