/* The integer structured-light path (sl_fx.c), small enough to run on Cortex-M0+ code
 * under QEMU: the integer atan2 against libm, exact columns, agreement with the
 * pde_real reference finish, and a sequence error caught. */
#include "testkit.h"
#include "slscene.h"

#ifdef TESTKIT_MINI
#define FW 40
#define FH 24
#define ATAN_N 4000
#else
#define FW 128
#define FH 80
#define ATAN_N 400000
#endif

static double turns_of(uint32_t a)
{
    return (double)a / 4294967296.0;
}

/* signed distance of two angles in turns, in [-1/2, 1/2) */
static double turn_diff(double a, double b)
{
    double d = fmod(a - b + 10.5, 1.0) - 0.5;
    return d;
}

static void test_integer_atan2_is_within_its_stated_error(void **state)
{
    uint64_t seed = 7;
    double worst = 0, worst_amp = 0;
    for (int n = 0; n < ATAN_N + 64; n++) {
        int32_t x, y;
        if (n < 64) {
            /* the axes, the diagonals, the extremes */
            static const int32_t v[8] = {0, 1, -1, 1000, -1000, (1 << 30) - 1, -(1 << 30) + 1, 3};
            x = v[n % 8];
            y = v[n / 8];
        } else {
            seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
            int bits = 1 + (int)((seed >> 59) % 30);
            double ang = (double)(seed >> 11) / 9007199254740992.0 * 2 * M_PI;
            double r = ldexp(1.0, bits) * (0.5 + 0.5 * (double)((seed >> 3) & 0xff) / 255.0);
            x = (int32_t)lround(r * cos(ang));
            y = (int32_t)lround(r * sin(ang));
        }
        uint32_t amp;
        uint32_t a = pde_sl_fx_atan2(y, x, &amp);
        if (x == 0 && y == 0) {
            assert_int_equal(a, 0);
            assert_int_equal(amp, 0);
            continue;
        }
        double want = atan2((double)y, (double)x) / (2 * M_PI);
        double e = fabs(turn_diff(turns_of(a), want));
        double h = hypot((double)x, (double)y);
        double ea = fabs((double)amp - h) - 1;
        /* below 2^10 the inputs themselves carry less than 2^-19 turn of angle */
        if (h >= 1024 && e > worst) {
            worst = e;
        }
        if (h < 1024 && e > 1.0 / h) {
            fail_msg("atan2(%d, %d) = %.9f turn, expected %.9f", (int)y, (int)x, turns_of(a), want);
        }
        worst_amp = fmax(worst_amp, ea / h);
        if (!(ea <= 0.004 * h)) {
            fail_msg("|(%d, %d)| = %u, expected %.1f within 0.4%% + 1", (int)x, (int)y, (unsigned)amp, h);
        }
    }
    print_message("  atan2: worst %.3g turn (2^%.1f), magnitude %.3g relative\n", worst,
                  log2(worst), worst_amp);
    if (!(worst <= ldexp(1.0, -19))) {
        fail_msg("atan2 error %.3g turn, stated 2^-19 = %.3g", worst, ldexp(1.0, -19));
    }
}

typedef struct small {
    scene s;
    pde_pattern pats[32];
    int n;
} small;

static void small_scene(small *m, double noise, int bits)
{
    scene_rig(&m->s, FW, FH, 1.0);
    m->s.pw = 256; /* a small projector: Gray 7..4, 14 frames */
    m->s.ph = 192;
    m->s.pfx = m->s.pfy = 300;
    m->s.pcx = 127.5;
    m->s.pcy = 95.5;
    m->s.noise = noise;
    m->s.bits = bits;
    scene_truth(&m->s);
    assert_ok(pde_pattern_standard_set(256, m->pats, 32, &m->n));
    assert_int_equal(m->n, 14);
}

static void check_against_truth_and_real(small *m, pde_sl_pixfmt fmt, double tol, const char *what)
{
    size_t np = (size_t)FW * FH;
    int32_t *xq = malloc(np * 4);
    uint16_t *mq = malloc(np * 2);
    uint8_t *sq = malloc(np), *sr = malloc(np);
    pde_real *xr = malloc(np * sizeof *xr), *mr = malloc(np * sizeof *mr);
    pde_sl_config cfg = scene_config(&m->s, m->pats, m->n);
    int err = scene_decode(&m->s, &cfg, NULL, fmt, 9, xq, mq, sq, xr, mr, sr);
    if (err != 0) {
        fail_msg("%s: decode returned %d", what, err);
    }
    double agree = 0, worst = 0;
    size_t lit = 0, valid = 0, same = 0;
    for (size_t i = 0; i < np; i++) {
        same += sq[i] == sr[i];
        if (!m->s.lit[i]) {
            assert_int_not_equal(sq[i], PDE_SL_VALID);
            continue;
        }
        lit++;
        if (sq[i] != PDE_SL_VALID) {
            continue;
        }
        valid++;
        double e = fabs(xq[i] / 65536.0 - scene_column(m->s.u[i]));
        worst = fmax(worst, e);
        if (!(e <= tol)) {
            fail_msg("%s: pixel %zu x %.4f, expected column %d", what, i, xq[i] / 65536.0,
                     scene_column(m->s.u[i]));
        }
        if (sr[i] == PDE_SL_VALID) {
            agree = fmax(agree, fabs(xq[i] / 65536.0 - (double)xr[i]));
            /* modulation: the fx path rounds the real one */
            assert_true(fabs((double)mq[i] - (double)mr[i]) <= 0.01 * (double)mr[i] + 1);
        }
    }
    print_message("  %s: %zu of %zu lit valid, worst %.2e px, fx vs real %.2e px, %zu of %zu "
                  "statuses equal\n", what, valid, lit, worst, agree, same, np);
    assert_true(valid == lit);
    assert_true(same == np);
    if (!(agree <= 2e-3)) {
        fail_msg("%s: fx and real differ by %.3g px, allowed 2e-3", what, agree);
    }
    free(xq);
    free(mq);
    free(sq);
    free(sr);
    free(xr);
    free(mr);
}

static void test_fx_decodes_exact_columns_and_agrees_with_the_reference(void **state)
{
    small m;
    small_scene(&m, 0, 10);
    check_against_truth_and_real(&m, PDE_SL_Y16, 0.02, "Y16 10-bit");
    check_against_truth_and_real(&m, PDE_SL_Y10P, 0.02, "RAW10");
    scene_free(&m.s);
    small_scene(&m, 0, 8);
    m.s.albedo = 180;
    m.s.black = m.s.ambient = 5;
    check_against_truth_and_real(&m, PDE_SL_Y8, 0.05, "Y8");
    scene_free(&m.s);
    small_scene(&m, 0, 12);
    m.s.albedo *= 4;
    check_against_truth_and_real(&m, PDE_SL_Y12P, 0.02, "RAW12");
    scene_free(&m.s);
}

static void test_fx_agrees_with_the_reference_on_noisy_frames(void **state)
{
    small m;
    small_scene(&m, 3, 10);
    m.s.continuous = 1;
    size_t np = (size_t)FW * FH;
    int32_t *xq = malloc(np * 4);
    uint8_t *sq = malloc(np), *sr = malloc(np);
    pde_real *xr = malloc(np * sizeof *xr);
    pde_sl_config cfg = scene_config(&m.s, m.pats, m.n);
    assert_int_equal(scene_decode(&m.s, &cfg, NULL, PDE_SL_Y16, 21, xq, NULL, sq, xr, NULL, sr), 0);
    size_t same = 0, both = 0;
    double agree = 0, se = 0;
    for (size_t i = 0; i < np; i++) {
        same += sq[i] == sr[i];
        if (sq[i] == PDE_SL_VALID && sr[i] == PDE_SL_VALID) {
            both++;
            agree = fmax(agree, fabs(xq[i] / 65536.0 - (double)xr[i]));
            se += pow(xq[i] / 65536.0 - m.s.u[i], 2);
        }
    }
    print_message("  noise 3 DN: %zu valid in both, fx vs real %.2e px, rms error %.3f px\n", both,
                  agree, sqrt(se / (double)both));
    assert_true(same >= np * 999 / 1000);
    assert_true(agree <= 2e-3);
    assert_true(both >= np * 9 / 10);
    free(xq);
    free(sq);
    free(sr);
    free(xr);
    scene_free(&m.s);
}

static void test_fx_int32_sums_decode_exact_columns(void **state)
{
    /* 5 steps (weights in Q(q)), 16-bit input: the int32 accumulators */
    small m;
    small_scene(&m, 0, 16);
    m.s.albedo *= 64;
    m.s.black *= 64;
    m.s.ambient *= 64;
    m.n = scene_sequence(m.pats, 256, 4, 1, 32, 5);
    check_against_truth_and_real(&m, PDE_SL_Y16, 0.02, "5 steps, 16-bit");
    scene_free(&m.s);
}

static void test_fx_catches_swapped_phase_steps(void **state)
{
    /* steps 0 and 2 exchanged: a perfect sinusoid mirrored in every half period, which
     * only the direction check sees */
    small m;
    small_scene(&m, 0, 10);
    const pde_pattern *shown[32];
    for (int k = 0; k < m.n; k++) {
        shown[k] = &m.pats[k];
    }
    shown[10] = &m.pats[12];
    shown[12] = &m.pats[10];
    size_t np = (size_t)FW * FH;
    int32_t *xq = malloc(np * 4);
    uint8_t *sq = malloc(np);
    pde_sl_config cfg = scene_config(&m.s, m.pats, m.n);
    int err = scene_decode(&m.s, &cfg, shown, PDE_SL_Y16, 1, xq, NULL, sq, NULL, NULL, NULL);
    assert_int_equal(err, PDE_ECORRUPT);
    /* and a lagging projector from the Gray code on: shadow or a sequence error */
    for (int k = 0; k < m.n; k++) {
        shown[k] = k < 2 ? &m.pats[k] : &m.pats[k - 1];
    }
    err = scene_decode(&m.s, &cfg, shown, PDE_SL_Y16, 1, xq, NULL, sq, NULL, NULL, NULL);
    size_t wrong = 0;
    for (size_t i = 0; i < np; i++) {
        wrong += err == 0 && sq[i] == PDE_SL_VALID &&
                 fabs(xq[i] / 65536.0 - scene_column(m.s.u[i])) > 0.5;
    }
    print_message("  lagging sync: verdict %d, %zu wrong pixels\n", err, wrong);
    assert_int_equal(wrong, 0);
    free(xq);
    free(sq);
    scene_free(&m.s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_integer_atan2_is_within_its_stated_error),
        cmocka_unit_test(test_fx_decodes_exact_columns_and_agrees_with_the_reference),
        cmocka_unit_test(test_fx_agrees_with_the_reference_on_noisy_frames),
        cmocka_unit_test(test_fx_int32_sums_decode_exact_columns),
        cmocka_unit_test(test_fx_catches_swapped_phase_steps),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
