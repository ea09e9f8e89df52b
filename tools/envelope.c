/*
 * envelope: WoundScan's operating envelope under hand motion (issue 10, item 8). A report,
 * not a test (`make accuracy` runs it; each capture takes seconds).
 *
 * Every cell is a capture rendered through the simulated HAL device at the real-camera
 * level (host-sim's level 4: dim background, depth-dependent defocus, moist saturating
 * bed, gamma error, interreflection, the opencv46 rig's lens distortion) with hand motion
 * per unit time: tremor RMS A at 8-12 Hz plus a drift of V mm/s (default 1), each frame
 * at its own time at 60 fps, truth at the sequence's mean pose. Rows: A = 0, 0.1, 0.2,
 * 0.3, 0.4, 0.5, 0.7 mm; columns: bowl-plane, limb-ulcer, heel-ulcer. Each cell: the
 * valid fraction of the lit pixels inside the true margin, the area and volume errors
 * with the true outline, or the refusal with its reason.
 *
 *   envelope [--patterns SET] [--drift V] [--level L] [--seed S] [--jobs N] [--markdown FILE]
 * Exit status: 0 the report was made (whatever it says), 1 failure, 2 usage error.
 */
#include "simrun.h"

#include <errno.h>

static const char *const usage_text =
    "usage: envelope [--patterns SET] [--drift MM_PER_S] [--level L] [--seed S] [--jobs N]\n"
    "                [--markdown FILE]\n"
    "  --patterns SET   the pattern set (default standard; pde_pattern_named_set names)\n"
    "  --drift V        hand drift in mm/s (default 1)\n"
    "  --level L        realism level (default 4, real)\n"
    "  --seed S         noise and motion seed of every cell (default 1)\n"
    "  --jobs N         captures in N processes at once (default 1)\n"
    "  --markdown FILE  also write the table as markdown (for docs/results.md)\n";

static const double g_tremor[] = {0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.7};
static const char *const g_scenes[] = {"bowl-plane", "limb-ulcer", "heel-ulcer"};
#define NT ((int)(sizeof g_tremor / sizeof g_tremor[0]))
#define NS ((int)(sizeof g_scenes / sizeof g_scenes[0]))

static void progress(const sr_cell *c, const sr_result *r)
{
    fprintf(stderr, "envelope: %s tremor %.1f mm: %s (%.1f s)\n", c->scene, c->tremor_rms_mm,
            r->measured ? "measured" : r->why, r->seconds);
}

static void cell_text(char *buf, size_t len, const sr_result *r)
{
    char a[32], v[32], w[256];
    if (r->measured) {
        sr_pct(a, sizeof a, r->area_pct);
        sr_pct(v, sizeof v, r->volume_pct);
        snprintf(buf, len, "%.1f%% valid, area %s%%, volume %s%%", 100.0 * r->valid_margin, a, v);
    } else {
        sr_short_why(w, sizeof w, r->why);
        if (r->scanned) {
            snprintf(buf, len, "%.1f%% valid; refused: %s", 100.0 * r->valid_margin, w);
        } else {
            snprintf(buf, len, "refused: %s", w);
        }
    }
}

static int usage_error(const char *what, const char *arg)
{
    fprintf(stderr, "envelope: %s%s (envelope --help)\n", what, arg);
    return 2;
}

int main(int argc, char **argv)
{
    const char *patterns = "standard", *md_path = NULL;
    double drift = 1.0;
    long level = SIM_LEVEL_REAL, jobs = 1;
    unsigned long long seed = 1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            fputs(usage_text, stdout);
            return 0;
        }
        if (i + 1 >= argc) {
            return usage_error("missing value after ", a);
        }
        const char *v = argv[++i];
        char *end;
        errno = 0;
        if (strcmp(a, "--patterns") == 0) {
            int n;
            if (pde_pattern_named_set(v, 1024, 768, NULL, 0, &n) != 0) {
                return usage_error("--patterns: not a named set: ", v);
            }
            patterns = v;
        } else if (strcmp(a, "--drift") == 0) {
            drift = strtod(v, &end);
            if (*v == '\0' || *end != '\0' || errno != 0 || !(drift >= 0 && drift <= 100)) {
                return usage_error("--drift: expected mm/s in [0, 100]: ", v);
            }
        } else if (strcmp(a, "--level") == 0) {
            level = sim_level_parse(v);
            if (level < 0) {
                return usage_error("--level: expected 0 to 4 or real: ", v);
            }
        } else {
            int c = sr_common_option("envelope", a, v, &seed, &jobs, &md_path);
            if (c == 0) {
                return usage_error("unknown option ", a);
            }
            if (c == 2) {
                return 2;
            }
        }
    }
    FILE *md = NULL;
    if (md_path != NULL && (md = fopen(md_path, "w")) == NULL) {
        fprintf(stderr, "envelope: %s: cannot create\n", md_path);
        return 1;
    }
    sr_cell cells[NT * NS];
    sr_result res[NT * NS];
    for (int t = 0; t < NT; t++) {
        for (int s = 0; s < NS; s++) {
            sr_cell *c = &cells[t * NS + s];
            memset(c, 0, sizeof *c);
            snprintf(c->scene, sizeof c->scene, "%s", g_scenes[s]);
            snprintf(c->patterns, sizeof c->patterns, "%s", patterns);
            c->level = (int)level;
            c->tremor_rms_mm = g_tremor[t];
            c->drift_mm_s = drift;
            c->no_level_tremor = true;
            c->seed = seed;
        }
    }
    double t0 = sr_now();
    int rc = sr_run_all(cells, NT * NS, (int)jobs, res, progress);
    double wall = sr_now() - t0;
    int frames = res[0].frames;
    char title[256];
    snprintf(title, sizeof title,
             "Operating envelope: level %ld, pattern set %s (%d frames, %.0f ms at 60 fps), drift %.2g mm/s, seed %llu",
             level, patterns, frames, frames * 1000.0 / 60.0, drift, seed);
    FILE *outs[2] = {stdout, md};
    for (int o = 0; o < 2; o++) {
        FILE *f = outs[o];
        if (f == NULL) {
            continue;
        }
        fprintf(f, "%s%s\n\n", o == 1 ? "### " : "", title);
        fprintf(f, "| tremor RMS mm |");
        for (int s = 0; s < NS; s++) {
            fprintf(f, " %s |", g_scenes[s]);
        }
        fprintf(f, "\n|---|");
        for (int s = 0; s < NS; s++) {
            fprintf(f, "---|");
        }
        fprintf(f, "\n");
        for (int t = 0; t < NT; t++) {
            fprintf(f, "| %.1f |", g_tremor[t]);
            for (int s = 0; s < NS; s++) {
                char buf[400];
                cell_text(buf, sizeof buf, &res[t * NS + s]);
                fprintf(f, " %s |", buf);
            }
            fprintf(f, "\n");
        }
        fprintf(f, "\nValid: lit pixels inside the true margin with a point. Errors: area and volume with the "
                   "true outline, against the truth at the sequence's mean pose. %d captures in %.0f s wall "
                   "(%ld jobs).\n\n",
                NT * NS, wall, jobs);
    }
    if (md != NULL && fclose(md) != 0) {
        fprintf(stderr, "envelope: %s: write error\n", md_path);
        return 1;
    }
    if (rc != 0) {
        fprintf(stderr, "envelope: a worker ended early; its cells say \"not run\"\n");
        return 1;
    }
    return 0;
}
