/* pdecore/mesh benchmarks (host, double pdecore): Delaunay time per point, mesh hole
 * filling time per unknown, the terrain example. One JSON line per measurement, the
 * median of several runs; a report, not a test. */
#include "bench.h"
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "pdecore/mesh.h"


/* CPU time of this process: on a shared machine it moves less than wall time */



/* medians of wall and CPU time over `runs` calls of fn(ctx); fn returns a pdecore status */
typedef struct timing {
    double wall_ms, cpu_ms;
} timing;

static void die(const char *what, int rc);

static timing time_runs(int (*fn)(void *), void *ctx, int runs, const char *what)
{
    double t[16], c[16];
    for (int r = 0; r < runs; r++) {
        double t0 = fw_now_ms(), c0 = fw_cpu_ms();
        int rc = fn(ctx);
        t[r] = fw_now_ms() - t0;
        c[r] = fw_cpu_ms() - c0;
        if (rc) {
            die(what, rc);
        }
    }
    timing tm = { bench_median(t, runs), bench_median(c, runs) };
    return tm;
}

static uint64_t rng = 88172645463325252ull;
static double unit(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0;
}

static void die(const char *what, int rc)
{
    fprintf(stderr, "bench_mesh: %s failed: %s (%d)\n", what, pde_strerror(rc), rc);
    exit(1);
}

typedef struct dl_ctx {
    const pde_real *x, *y;
    int n;
    int32_t *tri, *adj;
    int cap;
    int32_t *vmap;
    void *ws;
    size_t wsz;
    pde_mesh_delaunay_info info;
} dl_ctx;

static int run_delaunay(void *p)
{
    dl_ctx *c = p;
    return pde_mesh_delaunay(c->x, c->y, 1, c->n, c->tri, c->adj, c->cap, c->vmap, c->ws,
                             c->wsz, &c->info);
}

/* kind 0: uniform in the unit square, 1: regular grid (all cells cocircular),
 * 2: clustered (Gaussian blobs) */
static void bench_delaunay(const char *name, int kind, int n, int runs)
{
    pde_real *x = malloc((size_t)n * sizeof(pde_real)), *y = malloc((size_t)n * sizeof(pde_real));
    int side = (int)ceil(sqrt((double)n));
    for (int i = 0; i < n; i++) {
        if (kind == 0) {
            x[i] = unit();
            y[i] = unit();
        } else if (kind == 1) {
            x[i] = i % side;
            y[i] = i / side;
        } else {
            double cx = floor(unit() * 10) / 10, cy = floor(unit() * 10) / 10;
            double r = 0.02 * sqrt(-2 * log(unit() + 1e-300)), a = 6.283185307179586 * unit();
            x[i] = cx + r * cos(a);
            y[i] = cy + r * sin(a);
        }
    }
    int cap = pde_mesh_delaunay_capacity(n);
    size_t wsz = pde_mesh_delaunay_workspace_size(n);
    int32_t *tri = malloc((size_t)cap * 12), *adj = malloc((size_t)cap * 12);
    int32_t *vmap = malloc((size_t)n * sizeof(int32_t));
    void *ws = malloc(wsz);
    /* touch everything once so that page faults are not timed */
    memset(tri, 0, (size_t)cap * 12);
    memset(adj, 0, (size_t)cap * 12);
    memset(ws, 0, wsz);
    dl_ctx ctx = { x, y, n, tri, adj, cap, vmap, ws, wsz, { 0 } };
    timing tm = time_runs(run_delaunay, &ctx, runs, "pde_mesh_delaunay");
    pde_mesh_delaunay_info info = ctx.info;
    double med = tm.wall_ms, medc = tm.cpu_ms;
    printf("{\"bench\": \"%s\", \"points\": %d, \"triangles\": %d, \"runs\": %d, "
           "\"median_ms\": %.3f, \"ns_per_point\": %.1f, \"median_cpu_ms\": %.3f, "
           "\"cpu_ns_per_point\": %.1f, \"workspace_bytes\": %zu, \"output_bytes\": %zu}\n",
           name, n, info.ntri, runs, med, med * 1e6 / n, medc, medc * 1e6 / n, wsz,
           (size_t)cap * 24 + (size_t)n * 4);
    fflush(stdout);
    free(x);
    free(y);
    free(tri);
    free(adj);
    free(vmap);
    free(ws);
}

typedef struct fill_ctx {
    const pde_mesh_graph *g;
    const uint8_t *label;
    pde_real *u;
    const pde_real *u0;
    int n, order;
    void *ws;
    size_t wsz;
    pde_mesh_fill_info info;
} fill_ctx;

/* the copy of the start values is timed too: it is O(n), the solve far more */
static int run_fill(void *p)
{
    fill_ctx *c = p;
    memcpy(c->u, c->u0, (size_t)c->n * sizeof(pde_real));
    return pde_mesh_fill(c->g, c->label, c->u, c->order, 1e-8, 1000000, c->ws, c->wsz, &c->info);
}

/* a disk-shaped hole of the given diameter (in vertices) in an equilateral lattice */
static void bench_fill(int order, double diam, int runs)
{
    int side = (int)(1.2 * diam) + 14, n = side * side;
    pde_real *x = malloc((size_t)n * sizeof(pde_real)), *y = malloc((size_t)n * sizeof(pde_real));
    for (int j = 0; j < side; j++) {
        for (int i = 0; i < side; i++) {
            x[j * side + i] = i + 0.5 * (j & 1);
            y[j * side + i] = j * 0.8660254037844386;
        }
    }
    int cap = pde_mesh_delaunay_capacity(n);
    size_t dws = pde_mesh_delaunay_workspace_size(n);
    int32_t *tri = malloc((size_t)cap * 12), *adj = malloc((size_t)cap * 12);
    void *ws = malloc(dws);
    pde_mesh_delaunay_info info;
    int rc = pde_mesh_delaunay(x, y, 1, n, tri, adj, cap, NULL, ws, dws, &info);
    if (rc) {
        die("pde_mesh_delaunay", rc);
    }
    free(ws);
    int gcap = pde_mesh_graph_capacity(info.ntri);
    int32_t *start = malloc((size_t)(n + 1) * sizeof(int32_t)), *nbr = malloc((size_t)gcap * 4);
    pde_mesh_graph g;
    rc = pde_mesh_graph_build(tri, info.ntri, n, start, nbr, gcap, &g);
    if (rc) {
        die("pde_mesh_graph_build", rc);
    }
    uint8_t *label = malloc((size_t)n);
    pde_real *u0 = malloc((size_t)n * sizeof(pde_real)), *u = malloc((size_t)n * sizeof(pde_real));
    double cx = 0.5 * (side - 1), cy = 0.4330127 * (side - 1), rad = 0.5 * diam;
    int nfree = 0;
    for (int i = 0; i < n; i++) {
        double px = x[i] - cx, py = y[i] - cy;
        label[i] = px * px + py * py < rad * rad ? PDE_MESH_FREE : PDE_MESH_FIXED;
        nfree += label[i] == PDE_MESH_FREE;
        u0[i] = sin(px / rad) * cosh(py / rad) + 0.1 * px * py / (rad * rad);
    }
    size_t fws = pde_mesh_fill_workspace_size(n);
    ws = malloc(fws);
    fill_ctx ctx = { &g, label, u, u0, n, order, ws, fws, { 0, 0, 0 } };
    timing tm = time_runs(run_fill, &ctx, runs, "pde_mesh_fill");
    pde_mesh_fill_info fi = ctx.info;
    double med = tm.wall_ms, medc = tm.cpu_ms;
    printf("{\"bench\": \"mesh_fill\", \"order\": %d, \"hole_diameter\": %g, \"unknowns\": %d, "
           "\"vertices\": %d, \"tol\": 1e-8, \"iterations\": %d, \"runs\": %d, \"median_ms\": %.3f, "
           "\"ns_per_unknown\": %.1f, \"median_cpu_ms\": %.3f, \"cpu_ns_per_unknown_iteration\": %.2f}\n",
           order, diam, nfree, n, fi.iterations, runs, med, med * 1e6 / nfree, medc,
           medc * 1e6 / nfree / fi.iterations);
    fflush(stdout);
    free(ws);
    free(x);
    free(y);
    free(tri);
    free(adj);
    free(start);
    free(nbr);
    free(label);
    free(u0);
    free(u);
}

typedef struct terrain_ctx {
    const pde_real *xyz;
    int n;
    const pde_mesh_terrain_params *p;
    pde_real *zo;
    int32_t *tri, *adj;
    int cap;
    void *ws;
    size_t wsz;
} terrain_ctx;

static int run_terrain(void *q)
{
    terrain_ctx *c = q;
    return pde_mesh_terrain(c->xyz, c->xyz + 1, c->xyz + 2, 3, c->n, c->p, c->zo, c->tri, c->adj,
                            c->cap, NULL, c->ws, c->wsz);
}

static void bench_terrain(int n, int steps, int runs)
{
    pde_real *xyz = malloc((size_t)n * 3 * sizeof(pde_real));
    for (int i = 0; i < n; i++) {
        xyz[3 * i] = 100 * unit();
        xyz[3 * i + 1] = 100 * unit();
        xyz[3 * i + 2] = 3 * sin(xyz[3 * i] / 17) * cos(xyz[3 * i + 1] / 23) + 0.3 * (unit() - 0.5);
    }
    int cap = pde_mesh_delaunay_capacity(n);
    size_t wsz = pde_mesh_terrain_workspace_size(n);
    int32_t *tri = malloc((size_t)cap * 12), *adj = malloc((size_t)cap * 12);
    pde_real *zo = malloc((size_t)n * sizeof(pde_real));
    void *ws = malloc(wsz);
    memset(ws, 0, wsz);
    pde_mesh_terrain_params p = { steps, 0.5, true };
    terrain_ctx ctx = { xyz, n, &p, zo, tri, adj, cap, ws, wsz };
    timing tm = time_runs(run_terrain, &ctx, runs, "pde_mesh_terrain");
    double med = tm.wall_ms, medc = tm.cpu_ms;
    printf("{\"bench\": \"mesh_terrain\", \"points\": %d, \"steps\": %d, \"runs\": %d, "
           "\"median_ms\": %.3f, \"ns_per_point\": %.1f, \"median_cpu_ms\": %.3f, "
           "\"workspace_bytes\": %zu}\n", n, steps, runs, med, med * 1e6 / n, medc, wsz);
    fflush(stdout);
    free(xyz);
    free(tri);
    free(adj);
    free(zo);
    free(ws);
}

int main(void)
{
    const int sizes[] = { 1000, 10000, 100000, 1000000 };
    for (int k = 0; k < 4; k++) {
        bench_delaunay("delaunay", 0, sizes[k], sizes[k] >= 1000000 ? 5 : 9);
    }
    bench_delaunay("delaunay_grid", 1, 1000000, 5);
    bench_delaunay("delaunay_clustered", 2, 1000000, 5);
    const double diams[] = { 16, 32, 64, 128 };
    for (int order = 1; order <= 2; order++) {
        for (int k = 0; k < 4; k++) {
            bench_fill(order, diams[k], order == 2 && diams[k] >= 128 ? 3 : 5);
        }
    }
    bench_terrain(100000, 12, 5);
    return 0;
}
