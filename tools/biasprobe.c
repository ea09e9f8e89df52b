/*
 * biasprobe: where a capture's volume error comes from, by putting the simulator's true
 * surfaces in place of the measured ones (issue 15, "Honest uncertainty";
 * docs/results.md, "Honest uncertainty").
 *
 *   biasprobe SPEC [--smooth STEPS]
 *
 * SPEC is a "sim:SCENE[,noise=L][,seed=S][,jitter=MM]..." device (its scene at the
 * built-in pose). The capture is scanned and measured by the firmware (fw_scan_run,
 * fw_measure with its own outline), then its volume is measured again by
 * pde_wound_measure over the same margin with: the measured bed and lid (the
 * measurement's own volume before the inward excursions' gain), the true bed (host-sim's
 * camera Z, on each pixel's ray) under the measured lid, the measured bed under the
 * true lid (the skin with the wound taken away), both true, and both true with the true
 * margin. Each is printed in % of the true volume, with the inside's filled pixels:
 * how many, how many the decoder found in shadow, and their mean depth error (measured
 * - true camera Z) for the lit and the shadowed ones. Exit status 0, 1 on a failure,
 * 2 on a usage error.
 */
#include "fw/measure.h"
#include "fw/scan.h"
#include "hal/backend.h"
#include "hal/capture.h"
#include "pdecore/wound.h"
#include "sim/render.h"
#include "sim/scene.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* pde_wound_measure's volume (and area) of bed under lid within the margin xy */
static double volume_of(const pde_real *const bed[3], const pde_real *const lid[3], int w, int h,
                        const pde_real *xy, int nv, double *area)
{
    pde_wound_input in;
    memset(&in, 0, sizeof in);
    pde_wound_surface b = {bed[0], bed[1], bed[2], w, h, w, 1}, l = {lid[0], lid[1], lid[2], w, h, w, 1};
    in.bed = b;
    in.lid = l;
    in.margin_xy = xy;
    in.margin_n = nv;
    size_t bytes = pde_wound_workspace_size(&in);
    void *work = bytes ? malloc(bytes) : NULL;
    pde_wound_metrics wm;
    int rc = work ? pde_wound_measure(&in, work, bytes, &wm) : PDE_ENOSPC;
    free(work);
    if (rc) {
        return NAN;
    }
    *area = wm.value.area_mm2;
    return wm.value.volume_mm3;
}

/* camera Z of the scene at its nominal pose into z (NaN where nothing is hit), and the
 * SIM_PX_* flags into fl when not NULL */
static int geometry(const sim_scene *sc, int level, float *z, uint8_t *fl, size_t n)
{
    sim_optics o;
    char err[256];
    sim_optics_level(level, &o);
    sim_renderer *r = sim_renderer_create(sc, &o, err, sizeof err);
    if (r == NULL || sim_renderer_set_pose(r, NULL) != 0) {
        sim_renderer_destroy(r);
        return -1;
    }
    const sim_geom *g = sim_renderer_geom(r);
    if ((size_t)g->width * (size_t)g->height != n) {
        sim_renderer_destroy(r);
        return -1;
    }
    memcpy(z, g->z, n * sizeof *z);
    if (fl != NULL) {
        memcpy(fl, g->flags, n);
    }
    sim_renderer_destroy(r);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 2 || strncmp(argv[1], "sim:", 4) != 0) {
        fprintf(stderr, "usage: biasprobe sim:SCENE[,OPTS] [--smooth STEPS]\n");
        return 2;
    }
    const char *spec = argv[1];
    fw_measure_opts mo = fw_measure_defaults();
    for (int i = 2; i < argc; i++) {
        if (strcmp(argv[i], "--smooth") == 0 && i + 1 < argc) {
            mo.smooth_steps = atoi(argv[++i]);
        } else {
            fprintf(stderr, "biasprobe: unknown option '%s'\n", argv[i]);
            return 2;
        }
    }
    char scene[64];
    snprintf(scene, sizeof scene, "%s", spec + 4);
    scene[strcspn(scene, ",")] = '\0';
    const char *lv = strstr(spec, ",noise=");
    int level = lv != NULL ? atoi(lv + 7) : 2;
    char err[512];
    hal_device dev;
    const hal_backend *be = NULL;
    if (hal_device_open(spec, &dev, &be, err, sizeof err) != 0) {
        fprintf(stderr, "biasprobe: %s\n", err);
        return 1;
    }
    const hal_capture *cap = dev.capture;
    fw_scan s;
    if (fw_scan_run(&dev, NULL, &s, err, sizeof err) != 0) {
        fprintf(stderr, "biasprobe: scan: %s\n", err);
        return 1;
    }
    const int w = s.width, h = s.height;
    const size_t n = (size_t)w * (size_t)h;
    float *tz = malloc(n * sizeof *tz), *lz = malloc(n * sizeof *lz);
    uint8_t *fl = malloc(n), *raw = malloc(n);
    pde_real *T[3], *L[3];
    for (int a = 0; a < 3; a++) {
        T[a] = malloc(n * sizeof *T[a]);
        L[a] = malloc(n * sizeof *L[a]);
    }
    sim_scene sc, skin;
    if (!tz || !lz || !fl || !raw || !T[0] || !T[1] || !T[2] || !L[0] || !L[1] || !L[2] ||
        sim_scene_builtin(scene, &sc) != 0) {
        fprintf(stderr, "biasprobe: out of memory, or '%s' is no built-in scene\n", scene);
        return 1;
    }
    skin = sc;
    skin.margin.kind = SIM_MARGIN_NONE; /* the true lid: the skin without the wound */
    skin.profile.granulation_mm = 0;
    if (sim_scene_prepare(&sc, err, sizeof err) != 0 || sim_scene_prepare(&skin, err, sizeof err) != 0 ||
        geometry(&sc, level, tz, fl, n) != 0 || geometry(&skin, level, lz, NULL, n) != 0) {
        fprintf(stderr, "biasprobe: the truth geometry could not be computed\n");
        return 1;
    }
    for (size_t k = 0; k < n; k++) {
        raw[k] = isfinite(s.Z[k]) != 0;
    }
    static fw_measurement m;
    if (fw_measure(&s, cap, &mo, &m, err, sizeof err) != 0) {
        fprintf(stderr, "biasprobe: measure: %s\n", err);
        return 1;
    }
    const pde_lens *cam = &s.rig.camera;
    int inside = 0, filled = 0;
    double dz[2] = {0, 0}; /* the filled pixels' depth error: [0] lit, [1] shadowed */
    int nz[2] = {0, 0};
    for (int j = 0; j < h; j++) {
        for (int i = 0; i < w; i++) {
            size_t k = (size_t)j * (size_t)w + (size_t)i;
            pde_real xn = 0, yn = 0;
            pde_lens_undistort(cam, (pde_real)i, (pde_real)j, &xn, &yn);
            T[0][k] = xn * tz[k];
            T[1][k] = yn * tz[k];
            T[2][k] = tz[k];
            L[0][k] = xn * lz[k];
            L[1][k] = yn * lz[k];
            L[2][k] = lz[k];
            if (m.mask[k] != PDE_WOUND_INSIDE) {
                continue;
            }
            inside++;
            if (raw[k]) {
                continue;
            }
            filled++;
            int sh = (fl[k] & SIM_PX_LIT) == 0;
            if (isfinite(s.Z[k]) && isfinite(tz[k])) {
                dz[sh] += s.Z[k] - tz[k];
                nz[sh]++;
            }
        }
    }
    pde_real *xy = malloc(2 * (size_t)m.margin_n * sizeof *xy);
    pde_real *txy = malloc(2 * (size_t)cap->truth_margin_n * sizeof *txy);
    if (xy == NULL || txy == NULL) {
        return 1;
    }
    for (int i = 0; i < 2 * m.margin_n; i++) {
        xy[i] = (pde_real)m.margin[i];
    }
    for (int i = 0; i < cap->truth_margin_n; i++) {
        txy[2 * i] = (pde_real)cap->truth_margin[i][0];
        txy[2 * i + 1] = (pde_real)cap->truth_margin[i][1];
    }
    const pde_real *mb[3] = {s.X, s.Y, s.Z}, *ml[3] = {m.lid_X, m.lid_Y, m.lid_Z};
    const pde_real *tb[3] = {T[0], T[1], T[2]}, *tl[3] = {L[0], L[1], L[2]};
    struct { const char *name; const pde_real *const *bed, *const *lid; const pde_real *xy; int nv; } runs[] = {
        {"measured bed, measured lid", mb, ml, xy, m.margin_n},
        {"true bed, measured lid", tb, ml, xy, m.margin_n},
        {"measured bed, true lid", mb, tl, xy, m.margin_n},
        {"true bed, true lid", tb, tl, xy, m.margin_n},
        {"true bed, true lid, true margin", tb, tl, txy, cap->truth_margin_n},
    };
    double tv = cap->truth.volume_mm3, ta = cap->truth.area_mm2;
    printf("%s: truth V %.2f mm3, A %.2f mm2; reported V %+.3f%% (%.2f sd, sd %.2f mm3), inward "
           "excursions %.2f mm3, shadowed floor's range %.2f mm3\n", spec, tv, ta,
           100 * (m.report.m.volume_mm3 - tv) / tv, (m.report.m.volume_mm3 - tv) / m.report.sd.volume_mm3,
           (double)m.report.sd.volume_mm3, m.inward_mm3, m.shadow_unseen_mm3);
    for (size_t r = 0; r < sizeof runs / sizeof runs[0]; r++) {
        double a = NAN, v = volume_of(runs[r].bed, runs[r].lid, w, h, runs[r].xy, runs[r].nv, &a);
        printf("  %-32s V %+.3f%%  A %+.3f%%\n", runs[r].name, 100 * (v - tv) / tv, 100 * (a - ta) / ta);
    }
    printf("  inside %d px, filled %d (the decoder's shadow %d, %d moved behind the shadow line); "
           "filled depth error: unlit %d px %+.3f mm, lit %d px %+.3f mm\n", inside, filled, m.shadow_px,
           m.shadow_deepened_px, nz[1], nz[1] ? dz[1] / nz[1] : 0.0, nz[0], nz[0] ? dz[0] / nz[0] : 0.0);
    fw_measurement_free(&m);
    fw_scan_free(&s);
    be->close(&dev);
    return 0;
}
