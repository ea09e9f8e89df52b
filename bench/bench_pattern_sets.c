/*
 * Why the standard set: candidate pattern sets decoded from synthetic captures of a plane
 * under skin's subsurface blur (sigma 1.6, 2.4, 4 projector px = 0.2, 0.3, 0.5 mm at
 * 150 mm), 2 DN of noise at 10 bits, with and without a 10% projector gamma error. One
 * JSON line per set and condition: the fraction of lit pixels decoded valid and the rms
 * error of projector x against the truth (projector px). A report, not a timed test.
 */
#include <stdio.h>
#include <stdlib.h>

#include "slscene.h"

int main(void)
{
    static const struct {
        int low;
        double period;
        int steps;
        const char *name;
    } sets[] = {
        {4, 32, 4, "gray9-4_p32_n4_standard"},
        {3, 16, 4, "gray9-3_p16_n4"},
        {5, 64, 4, "gray9-5_p64_n4"},
        {4, 32, 3, "gray9-4_p32_n3"},
        {4, 32, 6, "gray9-4_p32_n6"},
    };
    static const double blurs[] = {1.6, 2.4, 4.0}, gammas[] = {1.0, 1.1};
    for (size_t k = 0; k < sizeof sets / sizeof sets[0]; k++) {
        for (int g = 0; g < 2; g++) {
            for (int b = 0; b < 3; b++) {
                scene s;
                scene_rig(&s, 256, 160, 3.0); /* 0.27 projector px per camera pixel */
                s.blur = blurs[b];
                s.noise = 2;
                s.continuous = 1;
                s.gamma = gammas[g];
                scene_truth(&s);
                pde_pattern pats[64];
                int n = scene_sequence(pats, 1024, sets[k].low, 1, sets[k].period, sets[k].steps);
                pde_sl_config cfg = scene_config(&s, pats, n);
                size_t np = (size_t)s.cw * s.ch;
                int32_t *x = malloc(np * 4);
                uint8_t *st = malloc(np);
                int err = scene_decode(&s, &cfg, NULL, PDE_SL_Y16, 5, x, NULL, st, NULL, NULL, NULL);
                size_t lit = 0, valid = 0, wrong = 0;
                double se = 0;
                for (size_t i = 0; i < np; i++) {
                    if (!s.lit[i]) {
                        continue;
                    }
                    lit++;
                    if (st[i] != PDE_SL_VALID) {
                        continue;
                    }
                    valid++;
                    double e = x[i] / 65536.0 - s.u[i];
                    se += e * e;
                    wrong += fabs(e) > 0.5;
                }
                printf("{\"bench\": \"pattern_set_%s\", \"frames\": %d, \"blur_px\": %.1f, "
                       "\"gamma\": %.1f, \"verdict\": %d, \"valid_fraction\": %.4f, "
                       "\"rms_px\": %.4f, \"wrong_period\": %zu}\n",
                       sets[k].name, n, blurs[b], gammas[g], err, (double)valid / (double)lit,
                       valid ? sqrt(se / (double)valid) : 0.0, wrong);
                free(x);
                free(st);
                scene_free(&s);
            }
        }
    }
    return 0;
}
