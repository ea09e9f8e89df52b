/* Timing of the Bloor-Wilson module on the host (double build): plan, solve, evaluation,
 * tessellation, quadrature, solid map and mass. One JSON line per measurement. */
#include "bench.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "pdecore/bw.h"


static void report(const char *what, const char *params, double seconds, int reps)
{
    printf("{\"bench\": \"bw_%s\", %s, \"us\": %.3f}\n", what, params, 1e6 * seconds / reps);
}

/* a wound-like bed: wavy rings shrinking and sinking to a deepest point */
static void rings(pde_real *c, int M, double R, double z)
{
    for (int j = 0; j < M; j++) {
        double v = 2 * M_PI * j / M, r = R * (1 + 0.15 * cos(2 * v) + 0.05 * sin(3 * v));
        c[3 * j] = r * cos(v);
        c[3 * j + 1] = r * sin(v);
        c[3 * j + 2] = z + 0.3 * sin(v);
    }
}

int main(void)
{
    static pde_real c[3][3 * PDE_BW_MAX_M], rem[2][24 * PDE_BW_MAX_M / 2], work[2 * PDE_BW_MAX_M];
    const pde_real deep[3] = {0, 0, -6}, top[3] = {0, 0, 0.5};
    const int Ns[2] = {8, 16}, Ms[2] = {64, 1024};
    pde_bw_patch bed, lid;
    for (int q = 0; q < 2; q++) {
        const int N = Ns[q], M = Ms[q];
        char params[80];
        snprintf(params, sizeof params, "\"N\": %d, \"M\": %d", N, M);
        pde_bw_plan plan;
        int reps = 200;
        double t0 = bench_now_s();
        for (int r = 0; r < reps; r++) {
            if (pde_bw_plan_init(&plan, 0.6, N, PDE_BW_POSITIONAL, 1.0 / 3, 2.0 / 3)) {
                return 1;
            }
        }
        report("plan", params, bench_now_s() - t0, reps);
        rings(c[0], M, 20, 0);
        rings(c[1], M, 14, -3);
        rings(c[2], M, 7, -5);
        pde_bw_curve cv[4] = {{c[0], M}, {c[1], M}, {c[2], M}, {deep, 1}};
        reps = M > 100 ? 20 : 200;
        t0 = bench_now_s();
        for (int r = 0; r < reps; r++) {
            if (pde_bw_solve(&plan, cv, 0, rem[0], sizeof rem[0], work, sizeof work, &bed)) {
                return 1;
            }
        }
        report("solve", params, bench_now_s() - t0, reps);
        pde_bw_point pt;
        reps = 20000;
        t0 = bench_now_s();
        double sink = 0;
        for (int r = 0; r < reps; r++) {
            pde_bw_eval(&bed, (r % 97) / 96.0, 0.001 * r, &pt);
            sink += pt.X[0];
        }
        report("eval", params, bench_now_s() - t0, reps);
        static pde_real xyz[3 * 64 * 256];
        static int32_t tri[3 * 2 * 64 * 256];
        int nv, nt;
        reps = 5;
        t0 = bench_now_s();
        for (int r = 0; r < reps; r++) {
            pde_bw_tessellate(&bed, 64, 256, xyz, NULL, 64 * 256, tri, 2 * 64 * 256, &nv, &nt);
        }
        report("tessellate_64x256", params, bench_now_s() - t0, reps);
        pde_real area;
        t0 = bench_now_s();
        for (int r = 0; r < reps; r++) {
            pde_bw_area(&bed, 0, 0, &area);
        }
        report("area_default_quadrature", params, bench_now_s() - t0, reps);
        if (sink == 12345.678) {
            printf("%g\n", sink);
        }
    }
    /* lid on the same margin (M = 64) and the solid map */
    const int M = 64;
    pde_bw_plan plan;
    pde_bw_plan_init(&plan, 0.6, 8, PDE_BW_POSITIONAL, 1.0 / 3, 2.0 / 3);
    rings(c[0], M, 20, 0);
    rings(c[1], M, 14, -3);
    rings(c[2], M, 7, -5);
    pde_bw_curve bc[4] = {{c[0], M}, {c[1], M}, {c[2], M}, {deep, 1}};
    pde_bw_solve(&plan, bc, 0, rem[0], sizeof rem[0], work, sizeof work, &bed);
    static pde_real l1[3 * 64], l2[3 * 64];
    rings(l1, M, 14, 0.3);
    rings(l2, M, 7, 0.45);
    pde_bw_curve lc[4] = {{c[0], M}, {l1, M}, {l2, M}, {top, 1}};
    pde_bw_solve(&plan, lc, 0, rem[1], sizeof rem[1], work, sizeof work, &lid);
    const pde_bw_patch *set[2] = {&lid, &bed};
    const int orient[2] = {-1, 1};
    pde_bw_props pr;
    pde_bw_properties(set, orient, 2, 0, 0, &pr);
    const pde_bw_patch *lp[1] = {&lid}, *bp[1] = {&bed};
    const pde_bw_chain lch = {lp, 1}, bch = {bp, 1};
    for (int nu = 8; nu <= 32; nu *= 2) {
        const int nvv = 4 * nu, nw = nu / 2;
        size_t need = pde_bw_solid_workspace_size(nu, nvv, nw);
        size_t nodes = (size_t)(nu + 1) * nvv * (nw + 1);
        void *w = malloc(need);
        pde_real *xyz = malloc(3 * nodes * sizeof(pde_real));
        pde_bw_solid_info info;
        double t0 = bench_now_s();
        int err = pde_bw_solid_map(&lch, &bch, nu, nvv, nw, xyz, w, need, &info);
        double t1 = bench_now_s();
        pde_real mass, fold;
        err |= pde_bw_solid_mass(xyz, nu, nvv, nw, 1, &mass, NULL, &fold);
        double t2 = bench_now_s();
        printf("{\"bench\": \"bw_solid\", \"grid\": \"%dx%dx%d\", \"nodes\": %zu, \"map_ms\": %.2f, "
               "\"mass_ms\": %.2f, \"cycles\": %d, \"rate\": %.3f, \"mass_vs_volume\": %.3g, "
               "\"err\": %d}\n", nu, nvv, nw, nodes, 1e3 * (t1 - t0), 1e3 * (t2 - t1), info.cycles,
               info.rate, mass / pr.volume - 1, err);
        free(w);
        free(xyz);
    }
    return 0;
}
