/*
 * Small helpers shared by the simulator's modules: one-line error messages, large
 * buffer allocation and 3-vector arithmetic.
 */
#ifndef WOUNDSIM_UTIL_H
#define WOUNDSIM_UTIL_H

#include <math.h>
#include <stddef.h>

/* Formats a one-line reason into err (when err is not NULL) and returns -1. */
int sim_fail(char *err, size_t errlen, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* A large buffer (2 MiB aligned, advised for transparent huge pages, which cuts the
 * page faults of first touch); release with free(). NULL when out of memory. */
void *sim_big_alloc(size_t bytes);

static inline double sim_dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline void sim_cross3(const double a[3], const double b[3], double c[3])
{
    double x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2], z = a[0] * b[1] - a[1] * b[0];
    c[0] = x;
    c[1] = y;
    c[2] = z;
}

static inline double sim_norm3(const double a[3])
{
    return sqrt(sim_dot3(a, a));
}

#endif
