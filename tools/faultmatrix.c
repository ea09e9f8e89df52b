/*
 * faultmatrix: every HAL and simulator fault knob at three strengths through the whole
 * measurement (the sim device, the capture session, decoding, fw_measure), against the
 * simulated wound's true area and volume. A report, not a test.
 *
 *   faultmatrix [--scene NAME] [--seed S] [--markdown FILE] [--quick]
 *
 * Each cell is "sim:SCENE,seed=S,KNOB=VALUE". Its outcome is either measured (area and
 * volume error against the truth, in % and in reported sd) or refused (the reason, as
 * woundscan would print it). A measured cell more than 5% off in area or volume, or more
 * than 3 sd off, is marked WRONG: the rule is a right number or a refusal. --quick runs
 * the middle strength only. Prints the table (markdown) on stdout and, with --markdown,
 * also into FILE. Exit status 0 (whatever the cells say), 1 on a failure of the tool
 * itself, 2 on a usage error.
 */
#include "fw/measure.h"
#include "fw/scan.h"
#include "hal/backend.h"
#include "hal/capture.h"
#include "hal/text.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct knob {
    const char *name;     /* as the sim device takes it */
    const char *what;     /* for the table */
    const char *value[3]; /* mild, medium, strong */
} knob;

static const knob g_knobs[] = {
    {"drop", "frames dropped (probability, or every N)", {"0.05", "0.2", "%3"}},
    {"latency", "projector latency (frames)", {"1", "2", "4"}},
    {"late", "frames flagged late", {"0.05", "0.2", "%3"}},
    {"drift", "hand drift (mm/s)", {"1/0/0", "5/0/0", "20/0/0"}},
    {"shift", "image shift (px per frame)", {"0.1/0", "0.5/0", "2/0"}},
    {"jitter", "outline trace jitter (mm RMS)", {"0.5", "2", "3"}},
    {"dup", "frames delivered twice", {"0.05", "0.2", "%3"}},
    {"sync", "frame-to-pattern offset (frames)", {"-1", "1", "2"}},
    {"corrupt", "frames flagged corrupt", {"0.05", "0.2", "%3"}},
    {"eio", "device I/O errors", {"0.02", "0.1", "@5"}},
    {"buferr", "buffer errors", {"0.05", "0.2", "%3"}},
    {"gain", "camera gain error", {"0.8", "1.2", "2"}},
    {"pgamma", "uncorrected projector gamma", {"1.5", "2.2", "3"}},
    {"expo", "exposure factor", {"0.5", "2", "5"}},
};

typedef struct cell {
    bool measured;
    double area_err, vol_err;    /* relative */
    double area_z, vol_z;        /* error / reported sd */
    char why[512];
} cell;

static void run_cell(const char *spec, cell *c)
{
    memset(c, 0, sizeof *c);
    hal_device dev;
    const hal_backend *b = NULL;
    char err[512] = "";
    if (hal_device_open(spec, &dev, &b, err, sizeof err) != 0) {
        snprintf(c->why, sizeof c->why, "%s", err);
        return;
    }
    const hal_capture *cap = dev.capture;
    fw_scan s;
    int rc = fw_scan_run(&dev, NULL, &s, err, sizeof err);
    if (rc == 0) {
        static fw_measurement m;
        fw_measure_opts mo = fw_measure_defaults();
        memset(&m, 0, sizeof m);
        rc = fw_measure(&s, cap, &mo, &m, err, sizeof err);
        if (rc == 0 && cap != NULL && cap->has_truth_metrics) {
            const fw_report *r = &m.report;
            double ta = cap->truth.area_mm2, tv = cap->truth.volume_mm3;
            c->measured = true;
            c->area_err = (r->m.area_mm2 - ta) / ta;
            c->vol_err = (r->m.volume_mm3 - tv) / tv;
            c->area_z = r->sd.area_mm2 > 0 ? fabs(r->m.area_mm2 - ta) / r->sd.area_mm2 : INFINITY;
            c->vol_z = r->sd.volume_mm3 > 0 ? fabs(r->m.volume_mm3 - tv) / r->sd.volume_mm3 : INFINITY;
        } else if (rc == 0) {
            snprintf(c->why, sizeof c->why, "measured, but the device gives no truth");
        }
        fw_measurement_free(&m);
        fw_scan_free(&s);
    }
    if (rc != 0) {
        snprintf(c->why, sizeof c->why, "%s", err);
    }
    b->close(&dev);
}

static bool wrong(const cell *c)
{
    return c->measured && (fabs(c->area_err) > 0.05 || fabs(c->vol_err) > 0.05 || c->area_z > 3 ||
                           c->vol_z > 3);
}

/* a reason fit for a table cell (no '|', no line breaks) */
static void cell_text(const char *s, FILE *f)
{
    for (; *s; s++) {
        fputc(*s == '|' ? '/' : (*s == '\n' ? ' ' : *s), f);
    }
}

static void row(FILE *f, const knob *k, const char *v, const cell *c)
{
    fprintf(f, "| %s=%s | %s | ", k->name, v, k->what);
    if (c->measured) {
        fprintf(f, "%s | %+.1f%% (%.1f sd) | %+.1f%% (%.1f sd) |\n", wrong(c) ? "**WRONG**" : "measured",
                100 * c->area_err, c->area_z, 100 * c->vol_err, c->vol_z);
    } else {
        fputs("refused | ", f);
        cell_text(c->why, f);
        fputs(" | |\n", f);
    }
}

int main(int argc, char **argv)
{
    const char *scene = "bowl-plane", *md = NULL;
    uint64_t seed = 1;
    bool quick = false;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--scene") == 0 && i + 1 < argc) {
            scene = argv[++i];
        } else if (strcmp(argv[i], "--seed") == 0 && i + 1 < argc) {
            if (!hal_parse_u64(argv[++i], 9007199254740992ull, &seed)) {
                fprintf(stderr, "faultmatrix: --seed %s: expected an integer 0..2^53\n", argv[i]);
                return 2;
            }
        } else if (strcmp(argv[i], "--markdown") == 0 && i + 1 < argc) {
            md = argv[++i];
        } else if (strcmp(argv[i], "--quick") == 0) {
            quick = true;
        } else {
            fprintf(stderr, "usage: faultmatrix [--scene NAME] [--seed S] [--markdown FILE] [--quick]\n");
            return 2;
        }
    }
    FILE *out[2] = {stdout, NULL};
    if (md != NULL && (out[1] = fopen(md, "w")) == NULL) {
        fprintf(stderr, "faultmatrix: %s: cannot be written\n", md);
        return 1;
    }
    char spec[256];
    snprintf(spec, sizeof spec, "sim:%s,seed=%llu", scene, (unsigned long long)seed);
    cell base;
    run_cell(spec, &base);
    if (!base.measured) {
        fprintf(stderr, "faultmatrix: %s without a fault: %s\n", spec, base.why);
        return 1;
    }
    for (int o = 0; o < 2 && out[o] != NULL; o++) {
        fprintf(out[o], "# Fault matrix: %s\n\n", spec);
        fprintf(out[o], "Each knob through `woundscan measure`'s pipeline (faultmatrix%s). Errors against "
                        "the simulator's truth; sd as reported. WRONG: a measured cell more than 5%% or "
                        "3 sd off.\n\n", quick ? " --quick" : "");
        fprintf(out[o], "| knob | fault | outcome | area error | volume error |\n|---|---|---|---|---|\n");
        fprintf(out[o], "| (none) | no fault | measured | %+.1f%% (%.1f sd) | %+.1f%% (%.1f sd) |\n",
                100 * base.area_err, base.area_z, 100 * base.vol_err, base.vol_z);
        fflush(out[o]);
    }
    int n = 0, nwrong = 0, nrefused = 0;
    for (size_t k = 0; k < sizeof g_knobs / sizeof g_knobs[0]; k++) {
        for (int s = quick ? 1 : 0; s < (quick ? 2 : 3); s++) {
            char cs[320];
            snprintf(cs, sizeof cs, "%s,%s=%s", spec, g_knobs[k].name, g_knobs[k].value[s]);
            cell c;
            run_cell(cs, &c);
            n++;
            nwrong += wrong(&c);
            nrefused += !c.measured;
            for (int o = 0; o < 2 && out[o] != NULL; o++) {
                row(out[o], &g_knobs[k], g_knobs[k].value[s], &c);
                fflush(out[o]);
            }
        }
    }
    for (int o = 0; o < 2 && out[o] != NULL; o++) {
        fprintf(out[o], "\n%d cells: %d measured right, %d WRONG, %d refused.\n", n, n - nwrong - nrefused,
                nwrong, nrefused);
    }
    if (out[1] != NULL && fclose(out[1]) != 0) {
        fprintf(stderr, "faultmatrix: %s: write error\n", md);
        return 1;
    }
    return 0;
}
