/*
 * templatefit: derives the PDE wound templates' class constants (pdecore/template.h) from
 * host-sim's template library, training set only (sim/library.h), and writes or checks
 * the table stored in the code (pdecore/src/template_table.h). Issue 16.
 *
 * The fit, per class, with L, W, D the truth's length, width and maximum depth:
 *   margin  e: the roughness pattern's amplitude per unit roughness, by a golden-section
 *           search for the least squares of log(P / sqrt(A)) template against truth
 *           (scale-free, so independent of k); then k^2 = k0 + k1 r by linear least
 *           squares of A_true / A_template(k = 1) on r (ellipse: k1 = 0)
 *   bed     the deepest point's offset f (slope: the mean distance of the truth's deepest
 *           point from the centre over L/2; else 0); the rings' sizes c_1 > c_2 on a grid
 *           of 0.05 (c_1 0.55..0.95, c_2 0.2..c_1 - 0.15), and for each, the rings' depths
 *           d_i by least squares through the origin of the true bed's mean depth on the
 *           ring rho = c_i (64 angles) against D; the grid point with the least
 *           sum of log^2(V_template / V_true); then one common scale of d_1, d_2 in
 *           0.8..1.25 by a golden-section search on the same sum (kept when it is lower)
 *   sd      RMS relative error of area, perimeter (per margin class) and volume (per
 *           margin and bed class) of the final templates on the training set
 *
 *   templatefit [--train N] [--write FILE] [--check FILE] [--quiet]
 * --write writes the table as C; --check compares FILE's numbers with the derived ones
 * (relative 1e-4: the last printed digit may move with the C library's rounding) and
 * exits 1 when they differ. Exit status: 0 done, 1 failure or mismatch, 2 usage error.
 */
#include "pdecore/template.h"
#include "sim/library.h"
#include "sim/scene.h"
#include "sim/truth.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NRHO 19 /* ring depth profile at rho = 0.05 .. 0.95 */
#define TRUTH_RES 2

typedef struct lib_item {
    sim_lib_wound w;
    sim_truth t;
    double ring_depth[NRHO]; /* mean depth on the ring rho = 0.05 (k + 1), mm */
    double offset;           /* deepest point's distance from the centre / (L / 2) */
} lib_item;

static const char *const usage_text =
    "usage: templatefit [--train N] [--write FILE] [--check FILE] [--quiet]\n"
    "  --train N     training wounds per class (default 24)\n"
    "  --write FILE  write the fitted table as C (pdecore/src/template_table.h)\n"
    "  --check FILE  compare FILE's table with the one derived now (exit 1 if they differ)\n";

static int build(const lib_item *it, const pde_template_table *tab, void *work, size_t bytes,
                 pde_template *out)
{
    pde_template_input in;
    sim_lib_template_input(&it->w, &it->t, &in);
    return pde_template_build(&in, tab, work, bytes, out);
}

static int load(lib_item *it, int margin, int bed, int i)
{
    sim_scene sc;
    if (sim_lib_truth(SIM_LIB_TRAIN, margin, bed, i, TRUTH_RES, &sc, &it->w, &it->t) != 0) {
        return -1;
    }
    for (int k = 0; k < NRHO; k++) {
        double rho = 0.05 * (k + 1), sum = 0;
        for (int j = 0; j < 64; j++) {
            double phi = 2 * M_PI * j / 64, r, dr;
            sim_margin_radius(&sc, phi, &r, &dr);
            sum += sim_depth(&sc, rho * r * cos(phi), rho * r * sin(phi), NULL, NULL);
        }
        it->ring_depth[k] = sum / 64;
    }
    const double *dp = it->t.deepest;
    it->offset = hypot(dp[0], dp[1]) / (0.5 * it->t.m.length_mm);
    return 0;
}

/* template / truth of a figure: 0 area, 1 volume, 2 perimeter, 3 perimeter / sqrt(area) */
static double ratio_of(const lib_item *it, const pde_template *t, int what)
{
    const pde_metrics *m = &it->t.m;
    switch (what) {
    case 0:
        return t->area_mm2 / m->area_mm2;
    case 1:
        return t->volume_mm3 / m->volume_mm3;
    case 2:
        return t->perimeter_mm / m->perimeter_mm;
    default:
        return (t->perimeter_mm / sqrt(t->area_mm2)) / (m->perimeter_mm / sqrt(m->area_mm2));
    }
}

/* Over the items of one class (margin < 0 or bed < 0: any): rms 0, the sum of squared
 * log ratios of a figure (INFINITY when a template fails); rms 1, the RMS relative error
 * (NaN when one fails or none is in the class). */
static double over_class(const lib_item *its, int n, int margin, int bed, int what, int rms,
                         const pde_template_table *tab, void *work, size_t bytes)
{
    double s = 0;
    int m = 0;
    for (int i = 0; i < n; i++) {
        const lib_item *it = &its[i];
        if ((margin >= 0 && it->w.margin != margin) || (bed >= 0 && it->w.bed != bed)) {
            continue;
        }
        pde_template t;
        if (build(it, tab, work, bytes, &t) != 0) {
            return rms ? NAN : INFINITY;
        }
        double r = ratio_of(it, &t, what);
        if (rms && getenv("TEMPLATEFIT_DEBUG") != NULL) {
            fprintf(stderr, "m%d b%d what %d: L %.2f W %.2f D %.2f r %.3f R %.1f: %+.2f%%\n",
                    it->w.margin, it->w.bed, what, it->t.m.length_mm, it->t.m.width_mm,
                    it->t.m.max_depth_mm, it->w.roughness, it->w.limb_radius_mm, 100 * (r - 1));
        }
        s += rms ? (r - 1) * (r - 1) : r > 0 ? log(r) * log(r) : 1e3;
        m++;
    }
    return !rms ? s : m ? sqrt(s / m) : NAN;
}

static double objective(const lib_item *its, int n, int margin, int bed, int what,
                        const pde_template_table *tab, void *work, size_t bytes)
{
    return over_class(its, n, margin, bed, what, 0, tab, work, bytes);
}

static double rms_rel(const lib_item *its, int n, int margin, int bed, int what,
                      const pde_template_table *tab, void *work, size_t bytes)
{
    return over_class(its, n, margin, bed, what, 1, tab, work, bytes);
}

static void fit_margin(const lib_item *its, int n, int mg, pde_template_table *tab, void *work,
                       size_t bytes)
{
    pde_template_margin_consts *mc = &tab->margin[mg];
    mc->k0 = 1;
    mc->k1 = 0;
    mc->e = 0;
    if (mg == PDE_TEMPLATE_IRREGULAR) {
        /* golden section on e in [0, 4] */
        double lo = 0, hi = 4, g = 0.5 * (sqrt(5.0) - 1);
        double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo), f1, f2;
        mc->e = (pde_real)x1;
        f1 = objective(its, n, mg, -1, 3, tab, work, bytes);
        mc->e = (pde_real)x2;
        f2 = objective(its, n, mg, -1, 3, tab, work, bytes);
        for (int it = 0; it < 40; it++) {
            if (f1 < f2) {
                hi = x2;
                x2 = x1;
                f2 = f1;
                x1 = hi - g * (hi - lo);
                mc->e = (pde_real)x1;
                f1 = objective(its, n, mg, -1, 3, tab, work, bytes);
            } else {
                lo = x1;
                x1 = x2;
                f1 = f2;
                x2 = lo + g * (hi - lo);
                mc->e = (pde_real)x2;
                f2 = objective(its, n, mg, -1, 3, tab, work, bytes);
            }
        }
        mc->e = (pde_real)(0.5 * (lo + hi));
    }
    /* k^2 = k0 + k1 r: least squares of q = A_true / A_template(k = 1) */
    double s1 = 0, sr = 0, srr = 0, sq = 0, srq = 0;
    for (int i = 0; i < n; i++) {
        const lib_item *it = &its[i];
        if (it->w.margin != mg) {
            continue;
        }
        pde_template t;
        if (build(it, tab, work, bytes, &t) != 0) {
            continue;
        }
        double q = it->t.m.area_mm2 / t.area_mm2, r = it->w.roughness;
        s1 += 1;
        sr += r;
        srr += r * r;
        sq += q;
        srq += r * q;
    }
    double det = s1 * srr - sr * sr;
    if (mg == PDE_TEMPLATE_IRREGULAR && det > 1e-12 * s1 * s1) {
        mc->k0 = (pde_real)((srr * sq - sr * srq) / det);
        mc->k1 = (pde_real)((s1 * srq - sr * sq) / det);
    } else {
        mc->k0 = (pde_real)(sq / s1);
    }
}

static void fit_bed(const lib_item *its, int n, int bed, pde_template_table *tab, void *work,
                    size_t bytes)
{
    pde_template_bed_consts *bc = &tab->bed[bed];
    double off = 0;
    int m = 0;
    for (int i = 0; i < n; i++) {
        if (its[i].w.bed == bed) {
            off += its[i].offset;
            m++;
        }
    }
    bc->offset = bed == PDE_TEMPLATE_SLOPE && m ? (pde_real)(off / m) : 0;
    double best = INFINITY;
    pde_template_bed_consts keep = *bc;
    for (int i1 = 10; i1 <= 18; i1++) {        /* c_1 = 0.05 (i1 + 1) */
        for (int i2 = 3; i2 <= i1 - 3; i2++) { /* c_2 = 0.05 (i2 + 1) */
            int idx[2] = {i1, i2};
            for (int k = 0; k < 2; k++) {
                double sdd = 0, sd2 = 0;
                for (int i = 0; i < n; i++) {
                    if (its[i].w.bed == bed) {
                        double D = its[i].t.m.max_depth_mm;
                        sdd += its[i].ring_depth[idx[k]] * D;
                        sd2 += D * D;
                    }
                }
                bc->ring_c[k] = (pde_real)(0.05 * (idx[k] + 1));
                bc->ring_d[k] = (pde_real)(sdd / sd2);
            }
            double f = objective(its, n, -1, bed, 1, tab, work, bytes);
            if (f < best) {
                best = f;
                keep = *bc;
            }
        }
    }
    *bc = keep;
    /* then one scale of both ring depths, golden section in [0.8, 1.25] */
    double lo = 0.8, hi = 1.25, g = 0.5 * (sqrt(5.0) - 1), d0 = keep.ring_d[0], d1 = keep.ring_d[1];
    for (int it = 0; it < 30; it++) {
        double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo), f[2];
        for (int q = 0; q < 2; q++) {
            double x = q ? x2 : x1;
            bc->ring_d[0] = (pde_real)(d0 * x);
            bc->ring_d[1] = (pde_real)(d1 * x);
            f[q] = objective(its, n, -1, bed, 1, tab, work, bytes);
        }
        if (f[0] < f[1]) {
            hi = x2;
        } else {
            lo = x1;
        }
    }
    double x = 0.5 * (lo + hi);
    bc->ring_d[0] = (pde_real)(d0 * x);
    bc->ring_d[1] = (pde_real)(d1 * x);
    if (objective(its, n, -1, bed, 1, tab, work, bytes) > best) {
        *bc = keep;
    }
}

static void emit(FILE *f, const pde_template_table *t, int ntrain)
{
    fprintf(f, "/* Generated by tools/templatefit from host-sim's template library (training set,\n"
               " * %d wounds per class): `build/bin/templatefit --write pdecore/src/template_table.h`;\n"
               " * `make check-template-table` checks it. Do not edit. */\n",
            ntrain);
    fprintf(f, "#ifndef PDECORE_TEMPLATE_TABLE_H\n#define PDECORE_TEMPLATE_TABLE_H\n");
    fprintf(f, "static const pde_template_table template_table_fitted = {\n    {\n");
    for (int m = 0; m < PDE_TEMPLATE_MARGINS; m++) {
        const pde_template_margin_consts *c = &t->margin[m];
        fprintf(f, "        {PDE_R(%.6g), PDE_R(%.6g), PDE_R(%.6g), PDE_R(%.6g), PDE_R(%.6g)}, /* %s */\n",
                (double)c->k0, (double)c->k1, (double)c->e, (double)c->sd_area, (double)c->sd_perimeter,
                pde_template_margin_name(m));
    }
    fprintf(f, "    },\n    {\n");
    for (int b = 0; b < PDE_TEMPLATE_BEDS; b++) {
        const pde_template_bed_consts *c = &t->bed[b];
        fprintf(f, "        {{PDE_R(%.6g), PDE_R(%.6g)}, {PDE_R(%.6g), PDE_R(%.6g)}, PDE_R(%.6g)}, /* %s */\n",
                (double)c->ring_c[0], (double)c->ring_c[1], (double)c->ring_d[0], (double)c->ring_d[1],
                (double)c->offset, pde_template_bed_name(b));
    }
    fprintf(f, "    },\n    {\n");
    for (int m = 0; m < PDE_TEMPLATE_MARGINS; m++) {
        fprintf(f, "        {PDE_R(%.6g), PDE_R(%.6g), PDE_R(%.6g), PDE_R(%.6g)},\n",
                (double)t->sd_volume[m][0], (double)t->sd_volume[m][1], (double)t->sd_volume[m][2],
                (double)t->sd_volume[m][3]);
    }
    fprintf(f, "    },\n    %d};\n#endif\n", t->train_wounds);
}

/* the numbers inside PDE_R(...) and the final count, in order */
static int numbers_of(const char *text, double *v, int cap)
{
    int n = 0;
    const char *p = text;
    while ((p = strstr(p, "PDE_R(")) != NULL && n < cap) {
        v[n++] = strtod(p + 6, NULL);
        p += 6;
    }
    const char *q = strstr(text, "},\n    ");
    const char *last = NULL;
    while (q != NULL) {
        last = q;
        q = strstr(q + 1, "},\n    ");
    }
    if (last != NULL && n < cap) {
        v[n++] = strtod(last + 7, NULL);
    }
    return n;
}

static int check(const char *path, const char *derived)
{
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        fprintf(stderr, "templatefit: cannot read %s\n", path);
        return 1;
    }
    static char text[16384];
    size_t len = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[len] = '\0';
    double a[64], b[64];
    int na = numbers_of(text, a, 64), nb = numbers_of(derived, b, 64);
    if (na != nb) {
        fprintf(stderr, "templatefit: %s holds %d numbers, the derived table %d\n", path, na, nb);
        return 1;
    }
    int bad = 0;
    for (int i = 0; i < na; i++) {
        if (!(fabs(a[i] - b[i]) <= 1e-4 * fmax(fabs(b[i]), 1e-3))) {
            fprintf(stderr, "templatefit: number %d of %s is %.6g, derived %.6g\n", i, path, a[i], b[i]);
            bad = 1;
        }
    }
    if (!bad) {
        printf("templatefit: %s matches the table derived from the training set (%d numbers)\n", path, na);
    }
    return bad;
}

int main(int argc, char **argv)
{
    int ntrain = 24, quiet = 0;
    const char *wpath = NULL, *cpath = NULL;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has = i + 1 < argc;
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            fputs(usage_text, stdout);
            return 0;
        } else if (strcmp(a, "--train") == 0 && has) {
            char *end;
            long v = strtol(argv[++i], &end, 10);
            if (*end || end == argv[i] || v < 2 || v > 1000) {
                fprintf(stderr, "templatefit: --train: expected 2..1000, got '%s'\n", argv[i]);
                return 2;
            }
            ntrain = (int)v;
        } else if (strcmp(a, "--write") == 0 && has) {
            wpath = argv[++i];
        } else if (strcmp(a, "--check") == 0 && has) {
            cpath = argv[++i];
        } else if (strcmp(a, "--quiet") == 0) {
            quiet = 1;
        } else {
            fprintf(stderr, "templatefit: unknown or incomplete option '%s'\n%s", a, usage_text);
            return 2;
        }
    }
    int n = ntrain * SIM_LIB_MARGINS * SIM_LIB_BEDS;
    lib_item *its = calloc((size_t)n, sizeof *its);
    size_t bytes = pde_template_workspace_size();
    void *work = malloc(bytes);
    if (its == NULL || work == NULL) {
        fprintf(stderr, "templatefit: out of memory\n");
        return 1;
    }
    int k = 0;
    for (int m = 0; m < SIM_LIB_MARGINS; m++) {
        for (int b = 0; b < SIM_LIB_BEDS; b++) {
            for (int i = 0; i < ntrain; i++) {
                if (load(&its[k++], m, b, i) != 0) {
                    fprintf(stderr, "templatefit: library wound %s %s %d: no truth\n",
                            sim_lib_margin_name(m), sim_lib_bed_name(b), i);
                    return 1;
                }
            }
        }
    }
    pde_template_table tab;
    memset(&tab, 0, sizeof tab);
    tab.train_wounds = n;
    for (int b = 0; b < PDE_TEMPLATE_BEDS; b++) { /* a start for the margin fit */
        tab.bed[b].ring_c[0] = (pde_real)0.8;
        tab.bed[b].ring_c[1] = (pde_real)0.45;
        tab.bed[b].ring_d[0] = (pde_real)0.6;
        tab.bed[b].ring_d[1] = (pde_real)0.9;
    }
    for (int m = 0; m < PDE_TEMPLATE_MARGINS; m++) {
        fit_margin(its, n, m, &tab, work, bytes);
    }
    for (int b = 0; b < PDE_TEMPLATE_BEDS; b++) {
        fit_bed(its, n, b, &tab, work, bytes);
    }
    for (int m = 0; m < PDE_TEMPLATE_MARGINS; m++) {
        tab.margin[m].sd_area = (pde_real)rms_rel(its, n, m, -1, 0, &tab, work, bytes);
        tab.margin[m].sd_perimeter = (pde_real)rms_rel(its, n, m, -1, 2, &tab, work, bytes);
        for (int b = 0; b < PDE_TEMPLATE_BEDS; b++) {
            tab.sd_volume[m][b] = (pde_real)rms_rel(its, n, m, b, 1, &tab, work, bytes);
        }
    }
    char *text = NULL;
    size_t tlen = 0;
    FILE *mem = open_memstream(&text, &tlen);
    if (mem == NULL) {
        return 1;
    }
    emit(mem, &tab, ntrain);
    fclose(mem);
    if (!quiet) {
        fputs(text, stdout);
    }
    int rc = 0;
    if (wpath != NULL) {
        FILE *f = fopen(wpath, "w");
        if (f == NULL || fputs(text, f) < 0 || fclose(f) != 0) {
            fprintf(stderr, "templatefit: cannot write %s\n", wpath);
            rc = 1;
        }
    }
    if (cpath != NULL) {
        rc |= check(cpath, text);
    }
    free(text);
    free(work);
    free(its);
    return rc;
}
