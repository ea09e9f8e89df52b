/* pdecore/grid in Q16.16 against the pde_real path: smoothing, the multigrid smoother,
 * residual, restriction and prolongation agree within their stated LSB; saturation
 * instead of wrap-around; invalid samples refused; nothing written past the buffers.
 * Small enough for Cortex-M0+ under QEMU. */
#include <stdlib.h>
#include <string.h>
#include "testkit.h"
#include "pdecore/grid.h"

enum { W = 30, H = 26, GUARD = 32 };

/* a non-convex region touching the top edge, an OUTSIDE hole, known elsewhere */
static uint8_t label_at(int x, int y)
{
    double dx = (x - 14.5) / 11.0, dy = (y - 10.0) / 9.0;
    int in = dx * dx + dy * dy < 1.0 && !(x > 18 && y > 12);
    if (in && x >= 12 && x <= 14 && y >= 9 && y <= 11) {
        return PDE_GRID_OUTSIDE;
    }
    return in ? PDE_GRID_UNKNOWN : PDE_GRID_KNOWN;
}

static double field(int x, int y, uint32_t *seed)
{
    *seed = *seed * 1664525u + 1013904223u;
    double noise = ((double)(*seed >> 8) / 16777216.0 - 0.5);
    return 3.0 * sin(0.21 * x) * cos(0.17 * y) + 0.8 * noise;
}

static double lsb_diff(int32_t q, pde_real r)
{
    return fabs((double)q - (double)r * 65536.0);
}

/* ---- smoothing ------------------------------------------------------------------------------- */

static void smoothing_case(int op, double omega, int steps, double bound)
{
    static int32_t q[W * H + 2 * GUARD];
    static pde_real r[W * H];
    static uint8_t lab[W * H];
    uint32_t seed = 5;
    for (int i = 0; i < W * H + 2 * GUARD; i++) {
        q[i] = 0x5A5A5A5A;
    }
    int32_t *qd = q + GUARD;
    for (int y = 0; y < H; y++) {
        for (int x = 0; x < W; x++) {
            lab[y * W + x] = label_at(x, y);
            qd[y * W + x] = pde_grid_to_fx((pde_real)field(x, y, &seed));
            r[y * W + x] = pde_grid_from_fx(qd[y * W + x]);
        }
    }
    pde_grid_fx gq = { qd, W, H, W, 1, lab, W };
    pde_grid gr = { r, W, H, W, 1, lab, W };
    size_t bq = pde_grid_smooth_fx_workspace_size(W), br = pde_grid_smooth_workspace_size(W);
    uint8_t *ws = malloc((bq > br ? bq : br) + GUARD);
    assert_non_null(ws);
    memset(ws + bq, 0xC3, GUARD);
    int32_t wq = (int32_t)(omega * 65536.0 + 0.5);
    assert_ok(pde_grid_smooth_fx(&gq, op, wq, steps, ws, bq));
    for (int k = 0; k < GUARD; k++) {
        assert_int_equal(ws[bq + k], 0xC3);
        assert_int_equal(q[k], 0x5A5A5A5A);
        assert_int_equal(q[GUARD + W * H + k], 0x5A5A5A5A);
    }
    assert_ok(pde_grid_smooth(&gr, op, (pde_real)wq / (pde_real)65536, steps, ws, br));
    double worst = 0;
    for (int i = 0; i < W * H; i++) {
        if (lab[i] == PDE_GRID_OUTSIDE) {
            continue;
        }
        double d = lsb_diff(qd[i], r[i]);
        worst = d > worst ? d : worst;
    }
    print_message("  smoothing %s, %d steps: fixed vs %s within %.2f LSB (bound %.1f)\n",
                  op == PDE_GRID_HARMONIC ? "harmonic" : "biharmonic", steps, TEST_REAL_NAME,
                  worst, bound);
    if (!(worst <= bound)) {
        fail_msg("largest difference %.2f LSB, stated bound %.1f", worst, bound);
    }
    free(ws);
}

static void test_fx_smoothing_matches_float_within_stated_lsb(void **state)
{
    const int steps[] = { 1, 4, 16 };
    for (int k = 0; k < 3; k++) {
        smoothing_case(PDE_GRID_BIHARMONIC, 0.5, steps[k], steps[k] / 2.0 + 1.0);
        smoothing_case(PDE_GRID_HARMONIC, 0.8, steps[k], steps[k] / 2.0 + 1.0);
    }
}

/* a spike at the top of the range saturates instead of wrapping to negative */
static void test_fx_smoothing_saturates_instead_of_wrapping(void **state)
{
    static int32_t q[W * H];
    static uint8_t lab[W * H];
    for (int i = 0; i < W * H; i++) {
        q[i] = (i % 2) ? INT32_MAX - 1 : INT32_MIN + 1;
        lab[i] = PDE_GRID_UNKNOWN;
    }
    for (int x = 0; x < W; x++) {
        lab[x] = PDE_GRID_KNOWN;
    }
    pde_grid_fx g = { q, W, H, W, 1, lab, W };
    static uint8_t ws[4096];
    assert_true(pde_grid_smooth_fx_workspace_size(W) <= sizeof(ws));
    assert_ok(pde_grid_smooth_fx(&g, PDE_GRID_BIHARMONIC, 40000, 1, ws, sizeof(ws)));
    /* an odd sample had the largest value and neighbours at the smallest: it moves down
     * but stays large; an even one moves up. None may flip sign by wrapping. */
    for (int i = W; i < W * H; i++) {
        if (i % 2) {
            assert_true(q[i] > 0);
        } else {
            assert_true(q[i] < 0);
        }
    }
    /* out-of-range weights */
    assert_int_equal(pde_grid_smooth_fx(&g, PDE_GRID_BIHARMONIC, 40960, 1, ws, sizeof(ws)),
                     PDE_EINVAL);
    assert_int_equal(pde_grid_smooth_fx(&g, PDE_GRID_HARMONIC, 65537, 1, ws, sizeof(ws)),
                     PDE_EINVAL);
}

static void test_fx_invalid_sample_is_refused_before_writing(void **state)
{
    static int32_t q[W * H], q0[W * H];
    static uint8_t lab[W * H];
    for (int y = 0; y < H; y++) {
        for (int x = 0; x < W; x++) {
            lab[y * W + x] = label_at(x, y);
            q[y * W + x] = (x + y) * 65536;
        }
    }
    q[2 * W + 14] = PDE_GRID_FX_INVALID;   /* a known sample next to the region */
    lab[2 * W + 14] = PDE_GRID_KNOWN;
    memcpy(q0, q, sizeof(q));
    pde_grid_fx g = { q, W, H, W, 1, lab, W };
    static uint8_t ws[4096];
    assert_int_equal(pde_grid_smooth_fx(&g, PDE_GRID_BIHARMONIC, 32768, 3, ws, sizeof(ws)),
                     PDE_EDOM);
    assert_memory_equal(q, q0, sizeof(q));
}

/* ---- multigrid kernels ------------------------------------------------------------------------ */

typedef struct pair {
    pde_grid_mg *r, *q;
    void *wr, *wq;
} pair;

static void pair_make(pair *p, int op, const uint8_t *lab)
{
    size_t br, bq;
    br = pde_grid_mg_workspace_size(lab, W, H, W, op, PDE_GRID_REAL, 0);
    assert_true(br > 0);
    bq = pde_grid_mg_workspace_size(lab, W, H, W, op, PDE_GRID_FX, 0);
    assert_true(bq > 0);
    p->wr = malloc(br);
    p->wq = malloc(bq + GUARD);
    assert_non_null(p->wr);
    assert_non_null(p->wq);
    memset((uint8_t *)p->wq + bq, 0x3C, GUARD);
    assert_ok(pde_grid_mg_init(lab, W, H, W, op, 0, p->wr, br, &p->r));
    assert_ok(pde_grid_mg_init_fx(lab, W, H, W, op, 0, p->wq, bq, &p->q));
    assert_int_equal(pde_grid_mg_levels(p->r), pde_grid_mg_levels(p->q));
    for (int k = 0; k < GUARD; k++) {
        assert_int_equal(((uint8_t *)p->wq)[bq + k], 0x3C);
    }
}

static void pair_free(pair *p)
{
    free(p->wr);
    free(p->wq);
}

/* Fills e and f of one level with the same values in both (zero off the unknowns). */
static void load_level(pair *p, int level, double fscale, uint32_t *seed)
{
    pde_grid_level lr, lq;
    assert_ok(pde_grid_mg_level(p->r, level, &lr));
    assert_ok(pde_grid_mg_level(p->q, level, &lq));
    assert_int_equal(lr.width, lq.width);
    pde_real *er = lr.e, *fr = lr.f;
    int32_t *eq = lq.e, *fq = lq.f;
    for (int j = 0; j < lr.height; j++) {
        for (int i = 0; i < lr.width; i++) {
            int o = j * lr.stride + i;
            if ((lr.label[o] & 3) != PDE_GRID_UNKNOWN) {
                continue;
            }
            int32_t e = pde_grid_to_fx((pde_real)field(i + lr.x0, j + lr.y0, seed));
            int32_t f = pde_grid_to_fx((pde_real)(fscale * field(j, i, seed)));
            eq[o] = e;
            fq[o] = f;
            er[o] = pde_grid_from_fx(e);
            fr[o] = pde_grid_from_fx(f);
        }
    }
}

/* the largest difference in LSB between an array of both hierarchies over the unknowns
 * of a level (which: 0 e, 1 f, 2 res) */
static double level_diff(pair *p, int level, int which)
{
    pde_grid_level lr, lq;
    assert_ok(pde_grid_mg_level(p->r, level, &lr));
    assert_ok(pde_grid_mg_level(p->q, level, &lq));
    const pde_real *ar = which == 0 ? lr.e : (which == 1 ? lr.f : lr.res);
    const int32_t *aq = which == 0 ? lq.e : (which == 1 ? lq.f : lq.res);
    double worst = 0;
    for (int o = 0; o < lr.height * lr.stride; o++) {
        if ((lr.label[o] & 3) == PDE_GRID_UNKNOWN) {
            double d = lsb_diff(aq[o], ar[o]);
            worst = d > worst ? d : worst;
        }
    }
    return worst;
}

static void kernels_case(int op)
{
    static uint8_t lab[W * H];
    for (int y = 0; y < H; y++) {
        for (int x = 0; x < W; x++) {
            lab[y * W + x] = label_at(x, y);
        }
    }
    pair p;
    pair_make(&p, op, lab);
    const char *name = op == PDE_GRID_HARMONIC ? "harmonic" : "biharmonic";
    uint32_t seed = 9;
    int nl = pde_grid_mg_levels(p.r);
    assert_true(nl >= 2);
    for (int l = 0; l < nl; l++) {
        /* the smoother: 2 sweeps forward, 2 back */
        load_level(&p, l, op == PDE_GRID_HARMONIC ? 0.5 : 2.0, &seed);
        assert_ok(pde_grid_mg_smooth(p.r, l, 2, false));
        assert_ok(pde_grid_mg_smooth_fx(p.q, l, 2, false));
        assert_ok(pde_grid_mg_smooth(p.r, l, 2, true));
        assert_ok(pde_grid_mg_smooth_fx(p.q, l, 2, true));
        double ds = level_diff(&p, l, 0);
        /* the residual of that */
        assert_ok(pde_grid_mg_residual(p.r, l));
        assert_ok(pde_grid_mg_residual_fx(p.q, l));
        double dr = level_diff(&p, l, 2);
        print_message("  %s level %d: smoother within %.2f LSB, residual within %.2f LSB\n",
                      name, l, ds, dr);
        if (!(ds <= 8.0)) {
            fail_msg("%s level %d: smoother differs by %.2f LSB, stated <= 8", name, l, ds);
        }
        if (!(dr <= 64.0)) {
            fail_msg("%s level %d: residual differs by %.2f LSB, stated <= 64", name, l, dr);
        }
        if (l + 1 < nl) {
            /* restriction of that residual; prolongation of fresh coarse values */
            assert_ok(pde_grid_mg_restrict(p.r, l));
            assert_ok(pde_grid_mg_restrict_fx(p.q, l));
            double dt = level_diff(&p, l + 1, 1);
            load_level(&p, l + 1, 1.0, &seed);
            load_level(&p, l, 1.0, &seed);
            assert_ok(pde_grid_mg_prolong(p.r, l));
            assert_ok(pde_grid_mg_prolong_fx(p.q, l));
            double dp = level_diff(&p, l, 0);
            print_message("  %s level %d->%d: restriction within %.2f LSB, prolongation within %.2f LSB\n",
                          name, l, l + 1, dt, dp);
            /* restriction sums up to 25 residuals, each within dr: the stated bound is
             * on top of what came in */
            if (!(dt <= 4.0 * dr + 1.0)) {
                fail_msg("%s restriction %d: %.2f LSB, stated <= 4 x %.2f + 1", name, l, dt, dr);
            }
            if (!(dp <= 1.0)) {
                fail_msg("%s prolongation %d: %.2f LSB, stated <= 1", name, l, dp);
            }
        }
    }
    /* wrong type, wrong level */
    assert_int_equal(pde_grid_mg_smooth(p.q, 0, 1, false), PDE_EINVAL);
    assert_int_equal(pde_grid_mg_smooth_fx(p.r, 0, 1, false), PDE_EINVAL);
    assert_int_equal(pde_grid_mg_restrict_fx(p.q, nl - 1), PDE_EINVAL);
    pair_free(&p);
}

static void test_fx_multigrid_kernels_match_float_biharmonic(void **state)
{
    kernels_case(PDE_GRID_BIHARMONIC);
}

static void test_fx_multigrid_kernels_match_float_harmonic(void **state)
{
    kernels_case(PDE_GRID_HARMONIC);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fx_smoothing_matches_float_within_stated_lsb),
        cmocka_unit_test(test_fx_smoothing_saturates_instead_of_wrapping),
        cmocka_unit_test(test_fx_invalid_sample_is_refused_before_writing),
        cmocka_unit_test(test_fx_multigrid_kernels_match_float_biharmonic),
        cmocka_unit_test(test_fx_multigrid_kernels_match_float_harmonic),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
