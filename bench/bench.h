/*
 * What every benchmark shares: the firmware's timers (fw/clock.h: fw_now_ms wall,
 * fw_cpu_ms thread CPU) and the median of a set of runs. Benchmarks report medians
 * (docs/results.md), as JSON lines.
 */
#ifndef WOUNDSCAN_BENCH_H
#define WOUNDSCAN_BENCH_H

#include <math.h>
#include <stdlib.h>

#include "fw/clock.h"

/* Wall time in seconds (fw_now_ms / 1000), for benchmarks that report seconds. */
static inline double bench_now_s(void)
{
    return 1e-3 * fw_now_ms();
}

static inline int bench_cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Sorts v[0..n) ascending and returns its median (the mean of the middle two for even
 * n; NaN for n = 0). */
static inline double bench_median(double *v, int n)
{
    if (n <= 0) {
        return NAN;
    }
    qsort(v, (size_t)n, sizeof *v, bench_cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

#endif
