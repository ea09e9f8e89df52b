/*
 * A small test runner for the emulated targets, implementing the subset of cmocka's
 * API that WoundScan's tests use, with cmocka's output lines, so the same test
 * sources build against Debian's cmocka on the host and against this on Cortex-M and
 * aarch64. A failed assert longjmps out of the test. Not for host use.
 */
#ifndef WOUNDSCAN_MINITEST_H
#define WOUNDSCAN_MINITEST_H

#include <setjmp.h>
#include <stdio.h>
#include <stdint.h>
#include <string.h>

typedef void (*CMUnitTestFunction)(void **state);
typedef int (*CMFixtureFunction)(void **state);

struct CMUnitTest {
    const char *name;
    CMUnitTestFunction test_func;
    CMFixtureFunction setup_func;
    CMFixtureFunction teardown_func;
    void *initial_state;
};

#define cmocka_unit_test(f) { #f, f, NULL, NULL, NULL }
#define cmocka_unit_test_setup_teardown(f, s, t) { #f, f, s, t, NULL }

extern jmp_buf minitest_jmp;
extern int minitest_skipped;

#define fail_msg(...) do { \
        printf("[   LINE   ] --- %s:%d: ", __FILE__, __LINE__); \
        printf(__VA_ARGS__); printf("\n"); longjmp(minitest_jmp, 1); \
    } while (0)
#define fail() fail_msg("failure")
#define skip() do { minitest_skipped = 1; longjmp(minitest_jmp, 2); } while (0)
#define print_message(...) printf(__VA_ARGS__)
#define print_error(...) printf(__VA_ARGS__)

#define assert_true(c) do { if (!(c)) fail_msg("%s", #c); } while (0)
#define assert_false(c) do { if (c) fail_msg("!(%s)", #c); } while (0)
#define assert_non_null(p) do { if ((p) == NULL) fail_msg("%s is NULL", #p); } while (0)
#define assert_null(p) do { if ((p) != NULL) fail_msg("%s is not NULL", #p); } while (0)
#define assert_int_equal(a, b) do { \
        long long a_ = (long long)(a), b_ = (long long)(b); \
        if (a_ != b_) fail_msg("%lld != %lld (%s, %s)", a_, b_, #a, #b); \
    } while (0)
#define assert_int_not_equal(a, b) do { \
        long long a_ = (long long)(a), b_ = (long long)(b); \
        if (a_ == b_) fail_msg("%lld == %lld (%s, %s)", a_, b_, #a, #b); \
    } while (0)
#define assert_in_range(v, lo, hi) do { \
        long long v_ = (long long)(v), l_ = (long long)(lo), h_ = (long long)(hi); \
        if (v_ < l_ || v_ > h_) fail_msg("%lld is not within %lld-%lld (%s)", v_, l_, h_, #v); \
    } while (0)
#define assert_memory_equal(a, b, n) do { \
        if (memcmp((a), (b), (n)) != 0) fail_msg("memory differs (%s, %s)", #a, #b); \
    } while (0)
#define assert_string_equal(a, b) do { \
        if (strcmp((a), (b)) != 0) fail_msg("\"%s\" != \"%s\"", (a), (b)); \
    } while (0)
#define assert_float_equal(a, b, e) do { \
        double a_ = (double)(a), b_ = (double)(b); \
        if (!(a_ - b_ <= (double)(e) && b_ - a_ <= (double)(e))) \
            fail_msg("%g != %g (%s, %s)", a_, b_, #a, #b); \
    } while (0)

int minitest_run(const char *group, const struct CMUnitTest *tests, size_t n,
                 CMFixtureFunction setup, CMFixtureFunction teardown);

#define cmocka_run_group_tests(t, s, d) \
    minitest_run(#t, (t), sizeof(t) / sizeof((t)[0]), (s), (d))
#define cmocka_run_group_tests_name(name, t, s, d) \
    minitest_run((name), (t), sizeof(t) / sizeof((t)[0]), (s), (d))

#endif
