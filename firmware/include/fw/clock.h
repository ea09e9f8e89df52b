/*
 * The firmware's in-process stage timer: monotonic milliseconds, for the --time
 * breakdowns and the benchmarks.
 */
#ifndef WOUNDSCAN_FW_CLOCK_H
#define WOUNDSCAN_FW_CLOCK_H

#include <time.h>

static inline double fw_now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e3 + (double)ts.tv_nsec * 1e-6;
}

#endif
