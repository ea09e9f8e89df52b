/*
 * uncertainty: how honest and how sharp the reported sd of area and volume is
 * (docs/measurements.md, "The outline's uncertainty"; issue 15).
 *
 *   uncertainty [--scene NAME] [--seeds N] [--first S] [--jitter MM] [--extra OPTS]
 *               [--margin-sd MM] [--edge-tol MM] [--smooth STEPS] [--quiet] [--suite]
 *
 * Measures "sim:SCENE,seed=S,jitter=MM[,OPTS]" for N seeds (default 20 from 1, jitter
 * 0.2 mm: a careful nurse's trace) through the whole pipeline (the sim device, the
 * scan, fw_measure) and prints, per seed, the area and volume with their reported sd
 * and their error against the simulator's truth in sd; then the seeds' scatter (the
 * sample sd), the mean reported sd and their ratio ("sharp" when within a factor of 2),
 * and the coverage: the fraction of measured seeds within 2 sd and within 3 sd of the
 * truth. Refused seeds are counted and their reasons printed.
 *
 *   uncertainty --suite [--first S]
 *
 * instead measures the accuracy suite's wounds (bowl-plane, limb-ulcer, heel-ulcer,
 * shallow-abrasion, deep-crater, granulating, bowl-limb) at noise levels 2 and 3 with the
 * true outline and with a 0.2 mm trace, seed S (default 1), and prints each cell's area
 * and volume error in reported sd and the coverage over all measured cells: the share
 * within 2 sd and within 3 sd, per figure. Exit status 0 (whatever the figures), 1 when
 * the tool itself fails, 2 on a usage error.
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

#define MAX_SEEDS 1000

typedef struct res {
    bool measured;
    double a, sa, ta, v, sv, tv;
    char why[512];
} res;

static void run(const char *spec, const fw_measure_opts *mo, res *r)
{
    memset(r, 0, sizeof *r);
    hal_device dev;
    const hal_backend *b = NULL;
    char err[512] = "";
    if (hal_device_open(spec, &dev, &b, err, sizeof err) != 0) {
        snprintf(r->why, sizeof r->why, "%s", err);
        return;
    }
    const hal_capture *cap = dev.capture;
    fw_scan s;
    int rc = fw_scan_run(&dev, NULL, &s, err, sizeof err);
    if (rc == 0) {
        static fw_measurement m;
        memset(&m, 0, sizeof m);
        rc = fw_measure(&s, cap, mo, &m, err, sizeof err);
        if (rc == 0 && cap != NULL && cap->has_truth_metrics) {
            r->measured = true;
            r->a = m.report.m.area_mm2;
            r->sa = m.report.sd.area_mm2;
            r->ta = cap->truth.area_mm2;
            r->v = m.report.m.volume_mm3;
            r->sv = m.report.sd.volume_mm3;
            r->tv = cap->truth.volume_mm3;
        } else if (rc == 0) {
            snprintf(r->why, sizeof r->why, "measured, but the device gives no truth");
        }
        fw_measurement_free(&m);
        fw_scan_free(&s);
    }
    if (rc != 0) {
        snprintf(r->why, sizeof r->why, "%s", err);
    }
    b->close(&dev);
}

static void summary(const char *what, const double *x, const double *sd, const double *t, int n)
{
    double mean = 0, msd = 0;
    int in2 = 0, in3 = 0;
    for (int i = 0; i < n; i++) {
        mean += x[i] / n;
        msd += sd[i] / n;
        double z = fabs(x[i] - t[i]) / sd[i];
        in2 += z <= 2;
        in3 += z <= 3;
    }
    double ss = 0;
    for (int i = 0; i < n; i++) {
        ss += (x[i] - mean) * (x[i] - mean);
    }
    double scatter = n > 1 ? sqrt(ss / (n - 1)) : NAN;
    double ratio = msd / scatter;
    printf("%s: mean %.2f, truth %.2f (%+.2f%%), scatter %.3f, mean reported sd %.3f, ratio %.2f (%s); "
           "within 2 sd %d/%d, within 3 sd %d/%d\n",
           what, mean, t[0], 100 * (mean - t[0]) / t[0], scatter, msd, ratio,
           ratio >= 0.5 && ratio <= 2 ? "sharp" : "NOT sharp", in2, n, in3, n);
}

static int run_suite(uint64_t seed, const fw_measure_opts *mo)
{
    static const char *const scenes[] = {"bowl-plane", "limb-ulcer", "heel-ulcer", "shallow-abrasion",
                                         "deep-crater", "granulating", "bowl-limb"};
    static const int levels[] = {2, 3};
    static const double jit[] = {0, 0.2};
    int n = 0, refused = 0, a2 = 0, a3 = 0, v2 = 0, v3 = 0;
    double worst_a = 0, worst_v = 0;
    for (size_t i = 0; i < sizeof scenes / sizeof scenes[0]; i++) {
        for (int l = 0; l < 2; l++) {
            for (int j = 0; j < 2; j++) {
                char spec[256];
                snprintf(spec, sizeof spec, "sim:%s,noise=%d,seed=%llu%s", scenes[i], levels[l],
                         (unsigned long long)seed, jit[j] > 0 ? ",jitter=0.2" : "");
                res r;
                run(spec, mo, &r);
                if (!r.measured) {
                    refused++;
                    printf("| %s | refused: %s | |\n", spec, r.why);
                    continue;
                }
                double za = fabs(r.a - r.ta) / r.sa, zv = fabs(r.v - r.tv) / r.sv;
                printf("| %s | %+.2f%% (%.1f sd) | %+.2f%% (%.1f sd) |\n", spec, 100 * (r.a - r.ta) / r.ta, za,
                       100 * (r.v - r.tv) / r.tv, zv);
                fflush(stdout);
                n++;
                a2 += za <= 2;
                a3 += za <= 3;
                v2 += zv <= 2;
                v3 += zv <= 3;
                worst_a = fmax(worst_a, za);
                worst_v = fmax(worst_v, zv);
            }
        }
    }
    printf("\n%d cells measured, %d refused; area within 2 sd %d/%d, within 3 sd %d/%d (worst %.1f sd); "
           "volume within 2 sd %d/%d, within 3 sd %d/%d (worst %.1f sd)\n", n, refused, a2, n, a3, n, worst_a,
           v2, n, v3, n, worst_v);
    return 0;
}

int main(int argc, char **argv)
{
    const char *scene = "bowl-plane", *extra = NULL;
    double jitter = 0.2, msd = -1, tol = 0, smooth = 0;
    uint64_t nseeds = 20, first = 1;
    bool quiet = false, suite = false;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        bool more = i + 1 < argc;
        if (strcmp(a, "--scene") == 0 && more) {
            scene = argv[++i];
        } else if (strcmp(a, "--extra") == 0 && more) {
            extra = argv[++i];
        } else if (strcmp(a, "--seeds") == 0 && more && hal_parse_u64(argv[i + 1], MAX_SEEDS, &nseeds) &&
                   nseeds >= 2) {
            i++;
        } else if (strcmp(a, "--first") == 0 && more && hal_parse_u64(argv[i + 1], 1u << 30, &first)) {
            i++;
        } else if (strcmp(a, "--jitter") == 0 && more && hal_parse_number(argv[i + 1], 0, 10, &jitter)) {
            i++;
        } else if (strcmp(a, "--margin-sd") == 0 && more && hal_parse_number(argv[i + 1], 0, 10, &msd)) {
            i++;
        } else if (strcmp(a, "--edge-tol") == 0 && more && hal_parse_number(argv[i + 1], 0, 10, &tol)) {
            i++;
        } else if (strcmp(a, "--smooth") == 0 && more && hal_parse_number(argv[i + 1], -1, 100, &smooth)) {
            i++;
        } else if (strcmp(a, "--suite") == 0) {
            suite = true;
        } else if (strcmp(a, "--quiet") == 0) {
            quiet = true;
        } else {
            fprintf(stderr, "usage: uncertainty [--scene NAME] [--seeds 2..%d] [--first S] [--jitter MM] "
                            "[--extra OPTS] [--margin-sd MM] [--edge-tol MM] [--smooth STEPS] [--quiet] [--suite]\n", MAX_SEEDS);
            return 2;
        }
    }
    static double A[MAX_SEEDS], SA[MAX_SEEDS], TA[MAX_SEEDS], V[MAX_SEEDS], SV[MAX_SEEDS], TV[MAX_SEEDS];
    fw_measure_opts mo = fw_measure_defaults();
    mo.margin_sd_mm = msd;
    mo.edge_tol_mm = tol;
    mo.smooth_steps = (int)smooth;
    if (suite) {
        return run_suite(first, &mo);
    }
    int n = 0, refused = 0;
    for (uint64_t k = 0; k < nseeds; k++) {
        char spec[512];
        snprintf(spec, sizeof spec, "sim:%s,seed=%llu,jitter=%g%s%s", scene, (unsigned long long)(first + k),
                 jitter, extra ? "," : "", extra ? extra : "");
        res r;
        run(spec, &mo, &r);
        if (!r.measured) {
            refused++;
            printf("%s: refused: %s\n", spec, r.why);
            continue;
        }
        A[n] = r.a, SA[n] = r.sa, TA[n] = r.ta, V[n] = r.v, SV[n] = r.sv, TV[n] = r.tv;
        if (!quiet) {
            printf("%s: area %.2f +- %.3f (%+.2f sd), volume %.2f +- %.3f (%+.2f sd)\n", spec, r.a, r.sa,
                   (r.a - r.ta) / r.sa, r.v, r.sv, (r.v - r.tv) / r.sv);
        }
        n++;
    }
    printf("%d seeds: %d measured, %d refused\n", (int)nseeds, n, refused);
    if (n >= 2) {
        summary("area", A, SA, TA, n);
        summary("volume", V, SV, TV, n);
    }
    return 0;
}
