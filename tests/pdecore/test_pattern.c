/* Patterns exactly as docs/capture-format.md defines them, and the standard set. */
#include <string.h>
#include "testkit.h"
#include "pdecore/pattern.h"
#include "pdecore/pdmath.h"
#include "pdecore/sl.h"

#if defined(PDE_REAL_FLOAT)
#define VTOL 2e-6
#else
#define VTOL 1e-13
#endif

static pde_pattern gray(int bit, bool inv)
{
    pde_pattern p;
    memset(&p, 0, sizeof p);
    p.kind = PDE_PATTERN_GRAY;
    p.axis = PDE_AXIS_X;
    p.bit = bit;
    p.inverted = inv;
    return p;
}

static pde_pattern phase(double period, int steps, int step)
{
    pde_pattern p;
    memset(&p, 0, sizeof p);
    p.kind = PDE_PATTERN_PHASE;
    p.axis = PDE_AXIS_X;
    p.period = (pde_real)period;
    p.steps = steps;
    p.step = step;
    return p;
}

static void test_gray_patterns_follow_the_reflected_binary_code(void **state)
{
    for (int b = 0; b < 10; b++) {
        for (int inv = 0; inv < 2; inv++) {
            pde_pattern p = gray(b, inv != 0);
            for (int c = 0; c < 1024; c++) {
                /* the spec's g(c) = c XOR (c >> 1), bit b */
                int g = c ^ (c >> 1);
                int on = ((g >> b) & 1) != inv;
                double v = (double)pde_pattern_value(&p, c);
                if (v != (double)on) {
                    fail_msg("gray bit %d%s at column %d: %g, expected %d", b, inv ? " inverted" : "",
                             c, v, on);
                }
            }
        }
    }
    /* neighbouring columns differ in exactly one bit, so a boundary blurs one bit only */
    for (int c = 1; c < 1024; c++) {
        int changed = 0;
        for (int b = 0; b < 10; b++) {
            pde_pattern p = gray(b, false);
            changed += pde_pattern_value(&p, c) != pde_pattern_value(&p, c - 1);
        }
        assert_int_equal(changed, 1);
    }
}

static void test_phase_patterns_follow_the_capture_format(void **state)
{
    static const double periods[] = {32, 20, 37.5, 1024};
    for (int k = 0; k < 4; k++) {
        for (int n = 3; n <= 8; n += 5) {
            for (int s = 0; s < n; s++) {
                pde_pattern p = phase(periods[k], n, s);
                for (int c = 0; c < 1024; c += 7) {
                    double want = 0.5 + 0.5 * cos(2 * M_PI * (c + 0.5) / periods[k] - 2 * M_PI * s / n);
                    assert_near(pde_pattern_value(&p, c), want, VTOL);
                }
            }
        }
    }
    /* white and black; axis y reads the row */
    pde_pattern w = {PDE_PATTERN_WHITE, PDE_AXIS_X, 0, false, 0, 0, 0};
    pde_pattern b = {PDE_PATTERN_BLACK, PDE_AXIS_X, 0, false, 0, 0, 0};
    assert_true(pde_pattern_value(&w, 5) == PDE_R(1));
    assert_true(pde_pattern_value(&b, 5) == PDE_R(0));
    pde_pattern y = gray(3, false);
    y.axis = PDE_AXIS_Y;
    pde_real row[64];
    assert_ok(pde_pattern_row(&y, 64, 64, 8, row));
    for (int x = 0; x < 64; x++) {
        assert_true(row[x] == pde_pattern_value(&y, 8));
    }
    pde_pattern px = phase(16, 4, 1);
    assert_ok(pde_pattern_row(&px, 64, 64, 3, row));
    for (int x = 0; x < 64; x++) {
        assert_true(row[x] == pde_pattern_value(&px, x));
    }
}

static void test_u8_rows_are_gamma_encoded(void **state)
{
    pde_pattern p = phase(32, 4, 2);
    uint8_t row[256];
    const double gammas[] = {1.0, 2.2};
    for (int g = 0; g < 2; g++) {
        assert_ok(pde_pattern_row_u8(&p, 256, 8, 0, (pde_real)gammas[g], row));
        for (int x = 0; x < 256; x++) {
            double v = 0.5 + 0.5 * cos(2 * M_PI * (x + 0.5) / 32 - M_PI);
            double want = 255 * pow(v, 1 / gammas[g]);
            assert_true(fabs(row[x] - want) <= 0.5 + 1e-3);
        }
    }
    assert_int_equal(pde_pattern_row_u8(&p, 256, 8, 0, PDE_R(0), row), PDE_EINVAL);
    assert_int_equal(pde_pattern_row_u8(&p, 256, 8, 8, PDE_R(1), row), PDE_EINVAL);
}

static void test_invalid_patterns_are_refused(void **state)
{
    pde_pattern p = gray(9, false);
    assert_ok(pde_pattern_check(&p, 1024, 768));
    p.bit = 10; /* 2^10 = 1024 is not < width */
    assert_int_equal(pde_pattern_check(&p, 1024, 768), PDE_EINVAL);
    p.bit = -1;
    assert_int_equal(pde_pattern_check(&p, 1024, 768), PDE_EINVAL);
    p = gray(9, false);
    p.axis = PDE_AXIS_Y; /* 2^9 < 768 */
    assert_ok(pde_pattern_check(&p, 1024, 768));
    p.bit = 10;
    assert_int_equal(pde_pattern_check(&p, 4096, 768), PDE_EINVAL);
    p.axis = (pde_axis)7;
    assert_int_equal(pde_pattern_check(&p, 1024, 768), PDE_EINVAL);
    pde_pattern q = phase(32, 4, 0);
    assert_ok(pde_pattern_check(&q, 1024, 768));
    q.steps = 2;
    assert_int_equal(pde_pattern_check(&q, 1024, 768), PDE_EINVAL);
    q.steps = 65;
    assert_int_equal(pde_pattern_check(&q, 1024, 768), PDE_EINVAL);
    q = phase(32, 4, 4);
    assert_int_equal(pde_pattern_check(&q, 1024, 768), PDE_EINVAL);
    q = phase(0, 4, 0);
    assert_int_equal(pde_pattern_check(&q, 1024, 768), PDE_EINVAL);
    q = phase(32, 4, 0);
    q.period = pde_nan();
    assert_int_equal(pde_pattern_check(&q, 1024, 768), PDE_EDOM);
    q.kind = (pde_pattern_kind)9;
    assert_int_equal(pde_pattern_check(&q, 1024, 768), PDE_EINVAL);
    assert_int_equal(pde_pattern_check(NULL, 1024, 768), PDE_EINVAL);
}

static void test_standard_set_is_white_black_gray_9_to_4_pairs_and_4_phase_steps(void **state)
{
    pde_pattern s[32];
    int n = -1;
    assert_ok(pde_pattern_standard_set(1024, NULL, 0, &n)); /* a count query */
    assert_int_equal(n, 18);
    assert_int_equal(pde_pattern_standard_set(1024, s, 17, &n), PDE_ENOSPC);
    assert_int_equal(n, 18);
    assert_ok(pde_pattern_standard_set(1024, s, 32, &n));
    assert_int_equal(s[0].kind, PDE_PATTERN_WHITE);
    assert_int_equal(s[1].kind, PDE_PATTERN_BLACK);
    for (int b = 9, k = 2; b >= PDE_STD_GRAY_LOW_BIT; b--, k += 2) {
        assert_int_equal(s[k].kind, PDE_PATTERN_GRAY);
        assert_int_equal(s[k].bit, b);
        assert_false(s[k].inverted);
        assert_int_equal(s[k + 1].bit, b);
        assert_true(s[k + 1].inverted);
        assert_int_equal(s[k].axis, PDE_AXIS_X);
    }
    for (int k = 14; k < 18; k++) {
        assert_int_equal(s[k].kind, PDE_PATTERN_PHASE);
        assert_true(s[k].period == PDE_R(PDE_STD_PERIOD));
        assert_int_equal(s[k].steps, PDE_STD_STEPS);
        assert_int_equal(s[k].step, k - 14);
    }
    for (int k = 0; k < 18; k++) {
        assert_ok(pde_pattern_check(&s[k], 1024, 768));
    }
    /* the Gray code stops where the phase period takes over: blocks of P / 2 */
    assert_int_equal(1 << PDE_STD_GRAY_LOW_BIT, PDE_STD_PERIOD / 2);
    /* other widths: the top bit follows the width */
    assert_ok(pde_pattern_standard_set(912, s, 32, &n));
    assert_int_equal(n, 18);
    assert_ok(pde_pattern_standard_set(1920, s, 32, &n));
    assert_int_equal(n, 20);
    assert_int_equal(s[2].bit, 10);
    assert_int_equal(pde_pattern_standard_set(63, s, 32, &n), PDE_EINVAL);
}

static void test_gray_top_bit_covers_the_width(void **state)
{
    for (int n = 2; n <= 16384; n = n * 3 / 2 + 1) {
        int b = pde_pattern_gray_top_bit(n);
        assert_true((1L << (b + 1)) >= n);
        assert_true(b == 0 || (1L << b) < n);
    }
    assert_int_equal(pde_pattern_gray_top_bit(1024), 9);
    assert_int_equal(pde_pattern_gray_top_bit(1025), 10);
}


/* every named set: its count (query, then full), every pattern valid for the projector,
 * ENOSPC one short, and its layout */
static void check_set(const char *name, int w, int h, int expect, pde_pattern *s, int cap)
{
    int n = -1;
    assert_ok(pde_pattern_named_set(name, w, h, NULL, 0, &n));
    assert_int_equal(n, expect);
    assert_int_equal(pde_pattern_named_set(name, w, h, s, expect - 1, &n), PDE_ENOSPC);
    assert_ok(pde_pattern_named_set(name, w, h, s, cap, &n));
    assert_int_equal(n, expect);
    for (int k = 0; k < n; k++) {
        assert_ok(pde_pattern_check(&s[k], w, h));
    }
}

static void test_named_sets_have_their_layouts(void **state)
{
    pde_pattern s[64];
    /* standard: the same as pde_pattern_standard_set */
    pde_pattern t[64];
    int n = 0;
    check_set("standard", 1024, 768, 18, s, 64);
    assert_ok(pde_pattern_standard_set(1024, t, 64, &n));
    for (int k = 0; k < 18; k++) {
        assert_int_equal(s[k].kind, t[k].kind);
        assert_int_equal(s[k].bit, t[k].bit);
        assert_int_equal(s[k].inverted, t[k].inverted);
        assert_int_equal(s[k].steps, t[k].steps);
        assert_int_equal(s[k].step, t[k].step);
        assert_true(s[k].period == t[k].period);
    }
    /* gray-full: every bit with its inverse */
    check_set("gray-full", 1024, 768, 22, s, 64);
    assert_int_equal(s[2].bit, 9);
    assert_int_equal(s[21].bit, 0);
    assert_true(s[21].inverted);
    /* real-gray on the 1824-column projector: white, black, bits 10..1, no inverses */
    check_set("real-gray", 1824, 1140, 12, s, 64);
    assert_int_equal(s[0].kind, PDE_PATTERN_WHITE);
    assert_int_equal(s[1].kind, PDE_PATTERN_BLACK);
    for (int k = 2; k < 12; k++) {
        assert_int_equal(s[k].kind, PDE_PATTERN_GRAY);
        assert_int_equal(s[k].bit, 12 - k);
        assert_false(s[k].inverted);
    }
    /* opencv46: x pairs 9..0, phase 16 x 4, y pairs 9..0 */
    check_set("opencv46", 1024, 768, 46, s, 64);
    for (int k = 2; k < 22; k++) {
        assert_int_equal(s[k].kind, PDE_PATTERN_GRAY);
        assert_int_equal(s[k].axis, PDE_AXIS_X);
        assert_int_equal(s[k].bit, 9 - (k - 2) / 2);
        assert_int_equal(s[k].inverted, (k % 2) == 1);
    }
    for (int k = 22; k < 26; k++) {
        assert_int_equal(s[k].kind, PDE_PATTERN_PHASE);
        assert_true(s[k].period == PDE_R(16));
        assert_int_equal(s[k].steps, 4);
        assert_int_equal(s[k].step, k - 22);
    }
    for (int k = 26; k < 46; k++) {
        assert_int_equal(s[k].kind, PDE_PATTERN_GRAY);
        assert_int_equal(s[k].axis, PDE_AXIS_Y);
        assert_int_equal(s[k].bit, 9 - (k - 26) / 2);
    }
    assert_int_equal(pde_pattern_named_set("opencv46", 1024, 512, s, 64, &n), PDE_EINVAL);
    /* fine-cue: period W/16 then W, 3 steps each, no references */
    check_set("fine-cue", 1824, 1140, 6, s, 64);
    for (int k = 0; k < 6; k++) {
        assert_int_equal(s[k].kind, PDE_PATTERN_PHASE);
        assert_int_equal(s[k].steps, 3);
        assert_int_equal(s[k].step, k % 3);
        assert_true(s[k].period == (k < 3 ? PDE_R(114) : PDE_R(1824)));
    }
    check_set("fine-cue4", 1024, 768, 8, s, 64);
    assert_true(s[0].period == PDE_R(64) && s[7].period == PDE_R(1024) && s[7].steps == 4);
    check_set("wb-fine-cue", 1024, 768, 8, s, 64);
    assert_int_equal(s[0].kind, PDE_PATTERN_WHITE);
    assert_int_equal(s[1].kind, PDE_PATTERN_BLACK);
    assert_true(s[2].period == PDE_R(64) && s[2].steps == 3);
    check_set("wb-fine-cue4", 1024, 768, 10, s, 64);
    assert_true(s[9].period == PDE_R(1024) && s[9].steps == 4 && s[9].step == 3);
    /* tri-freq: periods 64, 80 and 100 at 1024 columns (beats 320 and 400, their beat 1600) */
    check_set("tri-freq", 1024, 768, 9, s, 64);
    for (int k = 0; k < 9; k++) {
        const double periods[3] = {64, 80, 100};
        assert_true(s[k].period == (pde_real)periods[k / 3]);
        assert_int_equal(s[k].steps, 3);
    }
    check_set("short-gray", 1024, 768, 10, s, 64);
    assert_int_equal(s[2].bit, 9);
    assert_int_equal(s[6].bit, 5);
    assert_false(s[6].inverted);
    assert_true(s[7].period == PDE_R(64) && s[9].step == 2);
    /* the short candidates stay within 10 frames at 1024 columns */
    for (int i = 0; i < pde_pattern_named_set_count(); i++) {
        const char *nm = pde_pattern_named_set_name(i);
        assert_non_null(nm);
        assert_ok(pde_pattern_named_set(nm, 1024, 768, NULL, 0, &n));
        assert_true(n >= 6 && n <= 46);
    }
    assert_null(pde_pattern_named_set_name(pde_pattern_named_set_count()));
    assert_null(pde_pattern_named_set_name(-1));
}

static void test_unknown_named_sets_are_refused(void **state)
{
    pde_pattern s[8];
    int n = 5;
    assert_int_equal(pde_pattern_named_set("standar", 1024, 768, s, 8, &n), PDE_EINVAL);
    assert_int_equal(n, 0);
    assert_int_equal(pde_pattern_named_set("standard-", 1024, 768, s, 8, &n), PDE_EINVAL);
    assert_int_equal(pde_pattern_named_set("", 1024, 768, s, 8, &n), PDE_EINVAL);
    assert_int_equal(pde_pattern_named_set(NULL, 1024, 768, s, 8, &n), PDE_EINVAL);
    assert_int_equal(pde_pattern_named_set("fine-cue", 1024, 768, s, 8, NULL), PDE_EINVAL);
    assert_int_equal(pde_pattern_named_set("fine-cue", 0, 768, s, 8, &n), PDE_EINVAL);
    assert_int_equal(pde_pattern_named_set("fine-cue", 1024, 768, NULL, 8, &n), PDE_ENOSPC);
}

/* every named set is one the decoder takes (pde_sl_workspace_size accepts it) */
static void test_the_decoder_takes_every_named_set(void **state)
{
    pde_pattern p[64];
    for (int i = 0; i < pde_pattern_named_set_count(); i++) {
        const char *nm = pde_pattern_named_set_name(i);
        bool wide = strcmp(nm, "real-gray") == 0;
        int pw = wide ? 1824 : 1024, ph = wide ? 1140 : 768, n = 0;
        assert_ok(pde_pattern_named_set(nm, pw, ph, p, 64, &n));
        pde_sl_config c;
        memset(&c, 0, sizeof c);
        c.width = 64;
        c.height = 48;
        c.bit_depth = 10;
        c.proj_width = pw;
        c.proj_height = ph;
        c.patterns = p;
        c.count = n;
        int rc = pde_sl_check(&c);
        size_t bytes = pde_sl_workspace_size(&c);
        if (rc != 0) {
            fail_msg("%s: the decoder refuses it (%d)", nm, rc);
        }
        assert_true(bytes > 0);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gray_patterns_follow_the_reflected_binary_code),
        cmocka_unit_test(test_phase_patterns_follow_the_capture_format),
        cmocka_unit_test(test_u8_rows_are_gamma_encoded),
        cmocka_unit_test(test_invalid_patterns_are_refused),
        cmocka_unit_test(test_standard_set_is_white_black_gray_9_to_4_pairs_and_4_phase_steps),
        cmocka_unit_test(test_gray_top_bit_covers_the_width),
        cmocka_unit_test(test_named_sets_have_their_layouts),
        cmocka_unit_test(test_unknown_named_sets_are_refused),
        cmocka_unit_test(test_the_decoder_takes_every_named_set),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
