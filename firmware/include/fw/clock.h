/*
 * The firmware's in-process stage timers, for the --time breakdowns, the benchmarks and
 * the accuracy tool: milliseconds as double, from the Linux clocks.
 *  fw_now_ms  wall time (CLOCK_MONOTONIC): what a user waits
 *  fw_cpu_ms  this thread's CPU time (CLOCK_THREAD_CPUTIME_ID): on a shared machine the
 *             wall clock also counts the time other processes had the core
 * Only differences of two readings mean anything.
 */
#ifndef WOUNDSCAN_FW_CLOCK_H
#define WOUNDSCAN_FW_CLOCK_H

#include <time.h>

static inline double fw_clock_ms(clockid_t id)
{
    struct timespec ts;
    clock_gettime(id, &ts);
    return (double)ts.tv_sec * 1e3 + (double)ts.tv_nsec * 1e-6;
}

static inline double fw_now_ms(void)
{
    return fw_clock_ms(CLOCK_MONOTONIC);
}

static inline double fw_cpu_ms(void)
{
    return fw_clock_ms(CLOCK_THREAD_CPUTIME_ID);
}

#endif
