/*
 * seqtable: short pattern sequences against the standard set (issue 10, item 5). A report,
 * not a test (`make accuracy` runs it; each capture takes seconds).
 *
 * Each candidate set of at most 10 frames (pde_pattern_named_set: fine-cue, fine-cue4,
 * wb-fine-cue, wb-fine-cue4, tri-freq, short-gray) and today's 18-frame standard set is
 * rendered through the simulated HAL device on host-sim's six wound scenes (facing pose;
 * bowl-plane, limb-ulcer and heel-ulcer with --quick) in
 * three conditions: level 2 (skin, still), level 3 with hand motion per unit time instead
 * of its per-sequence tremor (tremor 0.3 mm RMS at 8-12 Hz plus 1 mm/s drift, 60 fps: a
 * shorter sequence sees less motion), and the real-camera level 4. The firmware scans and
 * measures each with the true outline. Per set and condition: frames, time at 60 fps, the
 * median valid fraction inside the margin, the median depth RMS and median |error| over
 * the tissue, the worst area and volume errors, and the refusals with their reasons (a
 * set the decoder does not take is refused, with the decoder's message).
 *
 *   seqtable [--quick] [--set NAME]... [--seed S] [--jobs N] [--markdown FILE]
 * Exit status: 0 the report was made (whatever it says), 1 failure, 2 usage error.
 */
#include "simrun.h"

#include <errno.h>

static const char *const usage_text =
    "usage: seqtable [--quick] [--set NAME]... [--seed S] [--jobs N] [--markdown FILE]\n"
    "  --quick          bowl-plane, limb-ulcer and heel-ulcer only (default: the six wound scenes)\n"
    "  --set NAME       only this pattern set (repeatable; default: standard and every short\n"
    "                   candidate)\n"
    "  --seed S         noise and motion seed (default 1)\n"
    "  --jobs N         captures in N processes at once (default 1)\n"
    "  --markdown FILE  also write the table as markdown (for docs/results.md)\n";

static const char *const g_default_sets[] = {"standard",     "fine-cue", "fine-cue4", "wb-fine-cue",
                                             "wb-fine-cue4", "tri-freq", "short-gray"};
static const char *const g_scenes[] = {"bowl-plane", "limb-ulcer", "heel-ulcer", "shallow-abrasion",
                                       "deep-crater", "granulating"};

typedef struct condition {
    const char *name;
    int level;
    double tremor, drift;
} condition;

static const condition g_conds[] = {
    {"level 2", 2, 0.0, 0.0},
    {"level 3, 0.3 mm + 1 mm/s", 3, 0.3, 1.0},
    {"real (4), 0.2 mm + 1 mm/s", 4, -1, -1},
};
#define NC ((int)(sizeof g_conds / sizeof g_conds[0]))

static void progress(const sr_cell *c, const sr_result *r)
{
    if (r->measured) {
        fprintf(stderr, "seqtable: %s level %d %s: measured, %.1f%% valid, area %+.2f%%, volume %+.2f%% (%.1f s)\n",
                c->patterns, c->level, c->scene, 100.0 * r->valid_margin, r->area_pct, r->volume_pct,
                r->seconds);
    } else {
        fprintf(stderr, "seqtable: %s level %d %s: %s (%.1f s)\n", c->patterns, c->level, c->scene, r->why,
                r->seconds);
    }
}

static double median(double *v, int n)
{
    if (n == 0) {
        return NAN;
    }
    qsort(v, (size_t)n, sizeof *v, sr_cmp);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static int usage_error(const char *what, const char *arg)
{
    fprintf(stderr, "seqtable: %s%s (seqtable --help)\n", what, arg);
    return 2;
}

int main(int argc, char **argv)
{
    const char *sets[16], *md_path = NULL;
    int nsets = 0;
    bool quick = false;
    long jobs = 1;
    unsigned long long seed = 1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            fputs(usage_text, stdout);
            return 0;
        }
        if (strcmp(a, "--quick") == 0) {
            quick = true;
            continue;
        }
        if (i + 1 >= argc) {
            return usage_error("missing value after ", a);
        }
        const char *v = argv[++i];
        if (strcmp(a, "--set") == 0) {
            int n;
            if (pde_pattern_named_set(v, 1024, 768, NULL, 0, &n) != 0) {
                return usage_error("--set: not a named set: ", v);
            }
            if (nsets == 16) {
                return usage_error("--set: at most 16 sets", "");
            }
            sets[nsets++] = v;
        } else {
            int c = sr_common_option("seqtable", a, v, &seed, &jobs, &md_path);
            if (c == 0) {
                return usage_error("unknown option ", a);
            }
            if (c == 2) {
                return 2;
            }
        }
    }
    if (nsets == 0) {
        for (size_t k = 0; k < sizeof g_default_sets / sizeof g_default_sets[0]; k++) {
            sets[nsets++] = g_default_sets[k];
        }
    }
    const int nscenes = quick ? 3 : (int)(sizeof g_scenes / sizeof g_scenes[0]);
    FILE *md = NULL;
    if (md_path != NULL && (md = fopen(md_path, "w")) == NULL) {
        fprintf(stderr, "seqtable: %s: cannot create\n", md_path);
        return 1;
    }
    const int n = nsets * NC * nscenes;
    sr_cell *cells = calloc((size_t)n, sizeof *cells);
    sr_result *res = calloc((size_t)n, sizeof *res);
    if (cells == NULL || res == NULL) {
        fprintf(stderr, "seqtable: out of memory\n");
        return 1;
    }
    for (int s = 0; s < nsets; s++) {
        for (int c = 0; c < NC; c++) {
            for (int k = 0; k < nscenes; k++) {
                sr_cell *x = &cells[(s * NC + c) * nscenes + k];
                snprintf(x->scene, sizeof x->scene, "%s", g_scenes[k]);
                snprintf(x->patterns, sizeof x->patterns, "%s", sets[s]);
                x->level = g_conds[c].level;
                x->tremor_rms_mm = g_conds[c].tremor;
                x->drift_mm_s = g_conds[c].drift;
                x->no_level_tremor = true;
                x->seed = seed * 1000u + (uint64_t)k;
            }
        }
    }
    double t0 = sr_now();
    int rc = sr_run_all(cells, n, (int)jobs, res, progress);
    double wall = sr_now() - t0;
    FILE *outs[2] = {stdout, md};
    for (int o = 0; o < 2; o++) {
        FILE *f = outs[o];
        if (f == NULL) {
            continue;
        }
        fprintf(f, "%sShort sequences against the standard set (%d scenes, facing pose, seed %llu)\n\n",
                o == 1 ? "### " : "", nscenes, seed);
        fprintf(f, "| set | frames | ms at 60 fps | condition | valid in margin (median) | depth RMS mm (median) "
                   "| median abs dz mm | worst area %% | worst volume %% | refused |\n");
        fprintf(f, "|---|---|---|---|---|---|---|---|---|---|\n");
        for (int s = 0; s < nsets; s++) {
            for (int c = 0; c < NC; c++) {
                const sr_result *r = &res[(s * NC + c) * nscenes];
                const sr_cell *x = &cells[(s * NC + c) * nscenes];
                double vm[16], dr[16], mad[16];
                int nv = 0, nd = 0, refused = 0;
                double wa = NAN, wv = NAN;
                char why[300] = "";
                for (int k = 0; k < nscenes; k++) {
                    if (r[k].scanned && isfinite(r[k].valid_margin)) {
                        vm[nv++] = r[k].valid_margin;
                    }
                    if (r[k].scanned && isfinite(r[k].depth_rms)) {
                        dr[nd] = r[k].depth_rms;
                        mad[nd++] = r[k].depth_mad;
                    }
                    if (r[k].measured) {
                        if (!(fabs(r[k].area_pct) <= fabs(wa))) {
                            wa = r[k].area_pct;
                        }
                        if (!(fabs(r[k].volume_pct) <= fabs(wv))) {
                            wv = r[k].volume_pct;
                        }
                    } else {
                        refused++;
                        if (why[0] == '\0') {
                            snprintf(why, sizeof why, ": %s (%s%s)", r[k].why, x[k].scene, k + 1 < nscenes ? ", ..." : "");
                        }
                    }
                }
                char a[32], v[32], w[320], vt[32], dt[32], mt[32];
                sr_pct(a, sizeof a, wa);
                sr_pct(v, sizeof v, wv);
                sr_short_why(w, sizeof w, why);
                double vmed = median(vm, nv), dmed = median(dr, nd), mmed = median(mad, nd);
                snprintf(vt, sizeof vt, isfinite(vmed) ? "%.1f%%" : "-", 100.0 * vmed);
                snprintf(dt, sizeof dt, isfinite(dmed) ? "%.3f" : "-", dmed);
                snprintf(mt, sizeof mt, isfinite(mmed) ? "%.3f" : "-", mmed);
                fprintf(f, "| %s | %d | %.0f | %s | %s | %s | %s | %s | %s | %d/%d%s |\n", sets[s], r[0].frames,
                        r[0].frames * 1000.0 / 60.0, g_conds[c].name, vt, dt, mt, a, v, refused, nscenes, w);
            }
        }
        fprintf(f, "\n%d captures in %.0f s wall (%ld jobs).\n\n", n, wall, jobs);
    }
    if (md != NULL && fclose(md) != 0) {
        fprintf(stderr, "seqtable: %s: write error\n", md_path);
        return 1;
    }
    free(cells);
    free(res);
    if (rc != 0) {
        fprintf(stderr, "seqtable: a worker ended early; its cells say \"not run\"\n");
        return 1;
    }
    return 0;
}
