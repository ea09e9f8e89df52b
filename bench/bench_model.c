/* Timing of the wound model (pdecore/model, host double build) at a realistic size: an
 * analytic wound seen by a 1280 x 800 camera at 150 mm with f = 1300 px (0.115 mm per
 * pixel), about 30k bed pixels inside the margin. One JSON line per case: the fit's
 * median and best time over the runs, with the defaults and with the RMS over every bed
 * sample, the RMS check alone, and the model's figures. */
#include "bench.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "pdecore/model.h"
#include "woundgen.h"



#define RUNS 15
#define K 512

int main(void)
{
    const double fpx = 1300;
    const struct {
        const char *name;
        wound w;
    } cases[] = {
        {"half_ellipsoid_plane", {.skin = SKIN_PLANE, .bed = BED_ELLIPSOID, .A = 15,
                                  .B = 10, .C = 5, .noise = 0.05, .seed = 1}},
        {"limb_cavity", {.skin = SKIN_CYLINDER, .bed = BED_ELLIPSOID, .A = 15, .B = 10,
                         .C = 5, .Rc = 40, .tilt = 0.1, .noise = 0.05, .seed = 3}},
        {"lobed_bowl_tilted", {.skin = SKIN_PLANE, .bed = BED_BOWL, .A = 14, .B = 10,
                              .C = 4, .slope = 0.3, .wobble = 0.12, .tilt = 0.2,
                              .noise = 0.05, .seed = 5}},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        const wound *w = &cases[c].w;
        int x0, y0, ww, wh;
        wound_window(w, fpx, &x0, &y0, &ww, &wh);
        const size_t np = (size_t)ww * (size_t)wh;
        pde_real *lid = malloc(3 * np * sizeof *lid), *bed = malloc(3 * np * sizeof *bed);
        uint8_t *mask = malloc(np);
        static pde_real margin[3 * K];
        if (lid == NULL || bed == NULL || mask == NULL) {
            return 1;
        }
        const int inside = wound_render(w, fpx, x0, y0, ww, wh, 0.04, lid, bed, mask);
        wound_margin(w, K, 0, margin);
        const pde_model_cloud cb = pde_model_cloud_grid(bed, ww, wh, mask, 2);
        const pde_model_cloud cl = pde_model_cloud_grid(lid, ww, wh, mask, 2);
        for (int all = 0; all < 2; all++) {
            pde_model_params p;
            pde_model_params_default(&p);
            if (all) {
                p.rms_points = -1; /* all */
            }
            const size_t need = pde_model_workspace_size(&p);
            void *work = malloc(need);
            static pde_model m;
            double t[RUNS];
            int err = 0;
            for (int r = 0; r < RUNS; r++) {
                const double t0 = bench_now_s();
                err |= pde_model_fit(margin, K, &cb, &cl, &p, work, need, &m);
                t[r] = bench_now_s() - t0;
            }
            qsort(t, RUNS, sizeof t[0], bench_cmp_double);
            printf("{\"bench\": \"model_fit\", \"case\": \"%s\", \"rms_points\": %d, "
                   "\"bed_samples\": %d, \"fit_samples\": %d, \"rms_samples\": %d, \"N\": %d, "
                   "\"radial\": %.1f, \"median_ms\": %.2f, \"min_ms\": %.2f, \"workspace\": %zu, "
                   "\"rms_mm\": %.4f, \"area_err\": %.2e, \"volume_err\": %.2e, "
                   "\"solid_vs_density_volume\": %.2e, \"err\": %d}\n",
                   cases[c].name, p.rms_points, m.bed_samples, m.fit_samples, m.rms_samples,
                   m.N, (double)m.radial, 1e3 * t[RUNS / 2], 1e3 * t[0], need,
                   (double)m.rms_mm, (double)m.area_mm2 / true_area(w) - 1,
                   (double)m.volume_mm3 / true_volume(w, 600) - 1,
                   (double)m.solid_mass_g / (double)m.mass_g - 1, err);
            if (all) {
                /* the check a record decoder runs: every bed sample against the patch */
                pde_model_rms_info ri;
                for (int r = 0; r < RUNS; r++) {
                    const double t0 = bench_now_s();
                    err |= pde_model_rms(&m.bed, &cb, 0, work, need, &ri);
                    t[r] = bench_now_s() - t0;
                }
                qsort(t, RUNS, sizeof t[0], bench_cmp_double);
                printf("{\"bench\": \"model_rms\", \"case\": \"%s\", \"samples\": %d, "
                       "\"median_ms\": %.2f, \"rms_mm\": %.4f, \"err\": %d}\n",
                       cases[c].name, ri.samples, 1e3 * t[RUNS / 2], (double)ri.rms_mm, err);
            }
            free(work);
        }
        (void)inside;
        free(lid);
        free(bed);
        free(mask);
    }
    return 0;
}
