/*
 * A program outside the tree that uses an installed pdecore, built with nothing but
 * `pkg-config --cflags --libs pdecore` (scripts/test-install.sh): it fills a square hole
 * in a plane with the biharmonic, all parameters defaulted, and checks that the plane
 * comes back (the clamped biharmonic reproduces affine data; the default tolerance, a
 * relative residual of 1e-6 or 1e-5 in float, leaves errors of about 1e-6 of the plane's
 * values of 3 to 12, and float rounding about 1e-5 more). Exit status 0 when
 * it does, 1 otherwise, with one line saying what came out.
 */
#include <pdecore/grid.h>
#include <pdecore/pde.h>

#include <stdio.h>
#include <stdlib.h>

enum { W = 24, H = 20 };

int main(void)
{
    static pde_real z[W * H];
    static uint8_t label[W * H];
    for (int y = 0; y < H; y++) {
        for (int x = 0; x < W; x++) {
            int hole = x >= 6 && x < 18 && y >= 5 && y < 15;
            label[y * W + x] = hole ? PDE_GRID_UNKNOWN : PDE_GRID_KNOWN;
            z[y * W + x] = hole ? PDE_R(0) : (pde_real)(0.5 * x - 0.25 * y + 3);
        }
    }
    pde_grid g = {z, W, H, W, 1, label, W};
    size_t bytes = pde_grid_inpaint_workspace_size(&g, NULL);
    void *work = bytes > 0 ? malloc(bytes) : NULL;
    if (work == NULL) {
        printf("pdecore_client: no workspace (%zu bytes)\n", bytes);
        return 1;
    }
    pde_grid_report rep;
    int err = pde_grid_inpaint(&g, NULL, work, bytes, &rep);
    free(work);
    if (err) {
        printf("pdecore_client: pde_grid_inpaint: %s\n", pde_strerror(err));
        return 1;
    }
    double worst = 0;
    for (int y = 0; y < H; y++) {
        for (int x = 0; x < W; x++) {
            double d = (double)z[y * W + x] - (0.5 * x - 0.25 * y + 3);
            d = d < 0 ? -d : d;
            worst = d > worst ? d : worst;
        }
    }
    double tol = PDE_REAL_IS_FLOAT ? 1e-3 : 1e-4;
    printf("pdecore_client: %d unknowns filled in %d cycles, largest error %.2e (%s)\n",
           rep.n_unknown, rep.cycles, worst, PDE_REAL_IS_FLOAT ? "float" : "double");
    return rep.n_unknown == 120 && worst <= tol ? 0 : 1;
}
