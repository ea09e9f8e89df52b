/*
 * What every WoundScan test includes: cmocka on the host, or on the emulated targets
 * (Cortex-M under QEMU, aarch64 under qemu-user) the small runner in tests/target/
 * that implements the part of cmocka's API the tests use. Plus tolerance asserts whose
 * failure message says what was expected and what came.
 */
#ifndef WOUNDSCAN_TESTKIT_H
#define WOUNDSCAN_TESTKIT_H

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <stdio.h>
#include <math.h>

#ifdef TESTKIT_MINI
#include "target/minitest.h"
#else
#include <cmocka.h>
#endif

/* |actual - expected| <= tol */
#define assert_near(actual, expected, tol) do { \
        double a_ = (double)(actual), e_ = (double)(expected), t_ = (double)(tol); \
        if (!(fabs(a_ - e_) <= t_)) { \
            fail_msg("%s = %.17g, expected %.17g within %.3g (off by %.3g)", \
                     #actual, a_, e_, t_, fabs(a_ - e_)); \
        } \
    } while (0)

/* |actual - expected| <= rel * max(|expected|, floor) */
#define assert_rel(actual, expected, rel, floor_) do { \
        double a_ = (double)(actual), e_ = (double)(expected), r_ = (double)(rel); \
        double s_ = fabs(e_) > (double)(floor_) ? fabs(e_) : (double)(floor_); \
        if (!(fabs(a_ - e_) <= r_ * s_)) { \
            fail_msg("%s = %.17g, expected %.17g within %.3g relative (off by %.3g)", \
                     #actual, a_, e_, r_, fabs(a_ - e_) / s_); \
        } \
    } while (0)

/* a pdecore call returned 0 */
#define assert_ok(call) do { \
        int rc_ = (call); \
        if (rc_ != 0) { \
            fail_msg("%s returned %d, expected 0", #call, rc_); \
        } \
    } while (0)

#if defined(PDE_REAL_FLOAT)
#define TEST_REAL_NAME "float"
#else
#define TEST_REAL_NAME "double"
#endif

#endif
