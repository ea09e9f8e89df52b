/* pdecore/grid in pde_real: inpainting reproduces harmonic and biharmonic functions, the
 * multigrid cycle count does not grow with the region, every region shape is solved or
 * refused with its reason, smoothing is the damped averaging update, nothing is written
 * outside the given buffers. */
#include <stdlib.h>
#include <string.h>
#include "testkit.h"
#include "pdecore/grid.h"

#if defined(PDE_REAL_FLOAT)
#define REAL_EPS 1.1920929e-07
#else
#define REAL_EPS 2.220446049250313e-16
#endif

static pde_real nan_r(void)
{
    return (pde_real)NAN;
}

/* ---- problems built by code ------------------------------------------------------------ */

typedef double (*field_fn)(double x, double y, int k);
typedef int (*shape_fn)(int x, int y, int w, int h, int k);  /* returns a label */

typedef struct problem {
    int w, h;
    pde_real *data;
    uint8_t *lab;
    double *exact;
    double scale;   /* physical units per sample */
} problem;

static void problem_make(problem *p, int w, int h, double scale, shape_fn shape, int ks,
                         field_fn f, int kf)
{
    p->w = w;
    p->h = h;
    p->scale = scale;
    p->data = malloc(sizeof(pde_real) * (size_t)w * (size_t)h);
    p->lab = malloc((size_t)w * (size_t)h);
    p->exact = malloc(sizeof(double) * (size_t)w * (size_t)h);
    assert_non_null(p->data);
    assert_non_null(p->lab);
    assert_non_null(p->exact);
    for (int y = 0; y < h; y++) {
        for (int x = 0; x < w; x++) {
            size_t i = (size_t)y * (size_t)w + (size_t)x;
            double u = (x - 0.5 * w) * scale, v = (y - 0.5 * h) * scale;
            p->exact[i] = f(u, v, kf);
            p->lab[i] = (uint8_t)shape(x, y, w, h, ks);
            p->data[i] = p->lab[i] == PDE_GRID_UNKNOWN ? (pde_real)0 : (pde_real)p->exact[i];
        }
    }
}

static void problem_free(problem *p)
{
    free(p->data);
    free(p->lab);
    free(p->exact);
}

static pde_grid problem_grid(problem *p)
{
    pde_grid g = { p->data, p->w, p->h, p->w, 1, p->lab, p->w };
    return g;
}

/* largest |u - exact| over the unknowns */
static double problem_err(const problem *p)
{
    double e = 0;
    for (size_t i = 0; i < (size_t)p->w * (size_t)p->h; i++) {
        if (p->lab[i] == PDE_GRID_UNKNOWN) {
            double d = fabs((double)p->data[i] - p->exact[i]);
            if (!(d <= e)) {
                e = d;
            }
        }
    }
    return e;
}

static int solve(problem *p, pde_grid_inpaint_params *prm, pde_grid_report *rep)
{
    pde_grid g = problem_grid(p);
    size_t bytes = pde_grid_inpaint_workspace_size(&g, prm);
    void *ws = bytes > 0 ? malloc(bytes) : NULL;
    int err = pde_grid_inpaint(&g, prm, ws, bytes, rep);
    free(ws);
    return err;
}

/* fields */
static double f_saddle(double x, double y, int k) { (void)k; return x * x - y * y; }
static double f_monomial(double x, double y, int k)
{
    /* the 10 monomials x^i y^j, i + j <= 3, k = 0..9; k = 10 a mix of all of them */
    static const int ij[10][2] = { {0,0},{1,0},{0,1},{2,0},{1,1},{0,2},{3,0},{2,1},{1,2},{0,3} };
    if (k < 10) {
        return pow(x, ij[k][0]) * pow(y, ij[k][1]);
    }
    double s = 0;
    for (int m = 0; m < 10; m++) {
        s += (0.3 + 0.17 * m) * (m & 1 ? -1 : 1) * pow(x, ij[m][0]) * pow(y, ij[m][1]);
    }
    return s;
}
static double f_r2logr(double x, double y, int k)
{
    /* r^2 log r about a centre outside the region, (-1.5, -1.2) */
    (void)k;
    double dx = x + 1.5, dy = y + 1.2, r2 = dx * dx + dy * dy;
    return 0.5 * r2 * log(r2);
}

/* shapes: k is a size parameter where it matters */
static int s_square(int x, int y, int w, int h, int k)
{
    /* an n x n block of unknowns (n = k), centred, 3 rings of known */
    int x0 = (w - k) / 2, y0 = (h - k) / 2;
    return (x >= x0 && x < x0 + k && y >= y0 && y < y0 + k) ? PDE_GRID_UNKNOWN : PDE_GRID_KNOWN;
}
static int s_disc(int x, int y, int w, int h, int k)
{
    double dx = x - 0.5 * w + 0.31, dy = y - 0.5 * h - 0.17;
    (void)k;
    return dx * dx + dy * dy < 0.16 * w * h ? PDE_GRID_UNKNOWN : PDE_GRID_KNOWN;
}
/* an L-shaped (non-convex) region with an island of known samples inside it */
static int s_l_island(int x, int y, int w, int h, int k)
{
    (void)k;
    int in = x >= w / 8 && x < 7 * w / 8 && y >= h / 8 && y < 7 * h / 8 &&
             !(x >= w / 2 && y < h / 2);
    int island = (x - w / 4) * (x - w / 4) + (y - 3 * h / 4 + 2) * (y - 3 * h / 4 + 2) < 9;
    return in && !island ? PDE_GRID_UNKNOWN : PDE_GRID_KNOWN;
}
/* a lid: a non-convex blob of unknowns, a ring of k known samples round it (Chebyshev
 * distance <= k), OUTSIDE beyond */
static int lid_in(int x, int y, int w, int h)
{
    double dx = (x - 0.5 * w) / (0.32 * w), dy = (y - 0.5 * h) / (0.26 * h);
    double r = sqrt(dx * dx + dy * dy), t = atan2(dy, dx);
    return r < 1.0 + 0.18 * cos(3 * t) + 0.07 * sin(5 * t);
}
static int s_lid(int x, int y, int w, int h, int k)
{
    if (lid_in(x, y, w, h)) {
        return PDE_GRID_UNKNOWN;
    }
    for (int b = -k; b <= k; b++) {
        for (int a = -k; a <= k; a++) {
            if (lid_in(x + a, y + b, w, h)) {
                return PDE_GRID_KNOWN;
            }
        }
    }
    return PDE_GRID_OUTSIDE;
}
/* Chebyshev distance from (x, y) to the lid's unknowns, up to 9 */
static int lid_dist(int x, int y, int w, int h)
{
    for (int k = 0; k < 9; k++) {
        for (int b = -k; b <= k; b++) {
            for (int a = -k; a <= k; a++) {
                if (lid_in(x + a, y + b, w, h)) {
                    return k;
                }
            }
        }
    }
    return 9;
}
/* unknowns touching the left, top and bottom edges; known only on the right */
static int s_border(int x, int y, int w, int h, int k)
{
    (void)y; (void)h; (void)k;
    return x < w - 3 ? PDE_GRID_UNKNOWN : PDE_GRID_KNOWN;
}
/* most of the grid unknown: known samples on a sparse lattice only */
static int s_sparse(int x, int y, int w, int h, int k)
{
    (void)w; (void)h;
    return (x % k == 0 && y % k == 0) ? PDE_GRID_KNOWN : PDE_GRID_UNKNOWN;
}

/* ---- inpainting: reproduction ------------------------------------------------------------- */

static void test_harmonic_inpaint_reproduces_saddle_on_l_shape_with_island(void **state)
{
    problem p;
    problem_make(&p, 64, 56, 1.0 / 32, s_l_island, 0, f_saddle, 0);
    pde_grid_inpaint_params prm;
    prm = (pde_grid_inpaint_params){.op = PDE_GRID_HARMONIC};
    prm.tol = PDE_REAL_IS_FLOAT ? (pde_real)1e-6 : (pde_real)1e-12;
    pde_grid_report rep;
    assert_ok(solve(&p, &prm, &rep));
    double err = problem_err(&p);
    print_message("  saddle (%s): %d unknowns, %d cycles, rate %.3f, max error %.2e\n",
                  TEST_REAL_NAME, rep.n_unknown, rep.cycles, (double)rep.rate, err);
    assert_near(err, 0, PDE_REAL_IS_FLOAT ? 2e-5 : 1e-10);
    problem_free(&p);
}

static void test_biharmonic_inpaint_reproduces_every_cubic(void **state)
{
    double worst = 0;
    for (int k = 0; k <= 10; k++) {
        problem p;
        problem_make(&p, 48, 44, 1.0 / 20, s_disc, 0, f_monomial, k);
        pde_grid_inpaint_params prm;
        prm = (pde_grid_inpaint_params){.op = PDE_GRID_BIHARMONIC};
        prm.tol = PDE_REAL_IS_FLOAT ? (pde_real)1e-6 : (pde_real)1e-13;
        pde_grid_report rep;
        assert_ok(solve(&p, &prm, &rep));
        double err = problem_err(&p);
        if (err > worst) {
            worst = err;
        }
        if (!(err <= (PDE_REAL_IS_FLOAT ? 2e-4 : 1e-9))) {
            fail_msg("monomial %d: max error %.3g, expected <= %.3g", k, err,
                     PDE_REAL_IS_FLOAT ? 2e-4 : 1e-9);
        }
        problem_free(&p);
    }
    print_message("  cubics (%s): worst max error %.2e over the 10 monomials and a mix\n",
                  TEST_REAL_NAME, worst);
}

/* r^2 log r is biharmonic away from its centre; the 13-point stencil is second order,
 * so the error must fall by about 4 when the spacing halves. */
static void test_biharmonic_inpaint_converges_to_r2logr_at_second_order(void **state)
{
    /* in float the algebraic error left at the residual float can reach (about 1e-6)
     * is 0.9e-4 to 3.6e-4 at 24^2, as large as the discretisation error there
     * (1.4e-4), and moves with the rounding (a constant added to the data moved the
     * ratio 12 -> 24 between 2.5 and 9.3): two octaves coarser there, where the
     * discretisation error dominates (ratio 8.7-9.3 under the same shifts) */
    double err[2];
    for (int m = 0; m < 2; m++) {
        int n = (m == 0 ? 24 : 48) / (PDE_REAL_IS_FLOAT ? 4 : 1);
        problem p;
        problem_make(&p, n + 6, n + 6, 2.0 / n, s_square, n, f_r2logr, 0);
        pde_grid_inpaint_params prm;
        prm = (pde_grid_inpaint_params){.op = PDE_GRID_BIHARMONIC};
        if (!PDE_REAL_IS_FLOAT) {
            prm.tol = (pde_real)1e-12;
        }
        pde_grid_report rep;
        assert_ok(solve(&p, &prm, &rep));
        err[m] = problem_err(&p);
        problem_free(&p);
    }
    print_message("  r^2 log r (%s): max error %.3e at h, %.3e at h/2 (ratio %.2f)\n",
                  TEST_REAL_NAME, err[0], err[1], err[0] / err[1]);
    assert_true(err[0] < 1e-2);
    if (!(err[0] / err[1] > 3.0)) {
        fail_msg("error ratio %.2f when h halves, expected > 3 (second order)", err[0] / err[1]);
    }
}

/* ---- inpainting: the cycle count does not grow ---------------------------------------- */

static int cycles_for(int op, int n, int accel, double *rate, int shape, double tol)
{
    problem p;
    int w = n + 8, h = n + 8;
    if (shape == 1) {
        problem_make(&p, w, h, 2.0 / n, s_border, 0, f_monomial, 10);
    } else {
        problem_make(&p, w, h, 2.0 / n, s_square, n, f_monomial, 10);
    }
    pde_grid_inpaint_params prm;
    prm = (pde_grid_inpaint_params){.op = op};
    prm.accel = accel;
    if (tol > 0) {
        prm.tol = (pde_real)tol;
    }
    pde_grid_report rep;
    int err = solve(&p, &prm, &rep);
    problem_free(&p);
    if (err) {
        fail_msg("%s %d^2: returned %d (why %d) after %d cycles, residual %.3g",
                 op == PDE_GRID_HARMONIC ? "harmonic" : "biharmonic", n, err, rep.why,
                 rep.cycles, (double)rep.rel_residual);
    }
    *rate = (double)rep.rate;
    return rep.cycles;
}

#ifndef TESTKIT_MINI
static const int sizes[] = { 32, 128, 512 };
#else
/* QEMU's 4 MiB: the biharmonic workspace bound at 128^2 (worst case for the stored
 * coarse rows, about 3.3 MB in float) does not fit beside the test's arrays */
static const int sizes[] = { 32, 64, 128 };
#endif
#define NSIZES ((int)(sizeof(sizes) / sizeof(sizes[0])))

static void check_bounded(const char *what, int op, int accel, int shape, int bound, double tol)
{
    for (int i = 0; i < NSIZES; i++) {
#ifdef TESTKIT_MINI
        if (op == PDE_GRID_BIHARMONIC && sizes[i] > 64) {
            continue;
        }
#endif
        if (PDE_REAL_IS_FLOAT && shape == 1 && op == PDE_GRID_BIHARMONIC && sizes[i] > 128) {
            /* known limit: a 512^2 plate clamped on one edge only loses definiteness in
             * float rounding (PCG breaks down; PDE_ECONV, docs/pdecore-grid.md) */
            continue;
        }
        double rate;
        int c = cycles_for(op, sizes[i], accel, &rate, shape, tol);
        print_message("  %s (%s) %d^2: %d cycles to %s, %.3f per cycle\n", what,
                      TEST_REAL_NAME, sizes[i], c, tol > 0 ? "1e-4" : "the default tolerance", rate);
        if (c > bound) {
            fail_msg("%s %d^2: %d cycles, expected <= %d at every size", what, sizes[i], c, bound);
        }
    }
}

static void test_biharmonic_pcg_cycle_count_is_bounded_across_sizes(void **state)
{
    check_bounded("biharmonic PCG+W", PDE_GRID_BIHARMONIC, PDE_GRID_PCG, 0, 9, 0);
}

static void test_biharmonic_w_cycle_count_is_bounded_across_sizes(void **state)
{
    check_bounded("biharmonic W", PDE_GRID_BIHARMONIC, PDE_GRID_VCYCLE, 0, 12, 0);
}

static void test_harmonic_cycle_count_is_bounded_across_sizes(void **state)
{
    check_bounded("harmonic PCG+V", PDE_GRID_HARMONIC, PDE_GRID_PCG, 0, 7, 0);
    check_bounded("harmonic V", PDE_GRID_HARMONIC, PDE_GRID_VCYCLE, 0, 9, 0);
}

static void test_region_touching_three_edges_converges_in_bounded_cycles(void **state)
{
    check_bounded("harmonic, free edges", PDE_GRID_HARMONIC, PDE_GRID_PCG, 1, 8, 0);
    /* clamped on one edge only, the plate is nearly singular: in float its rounding floor
     * is near 2e-5 relative, so float asks for 1e-4 */
    check_bounded("biharmonic, free edges", PDE_GRID_BIHARMONIC, PDE_GRID_PCG, 1, 13,
                  PDE_REAL_IS_FLOAT ? 1e-4 : 0);
}

/* ---- inpainting: shapes, refusals ----------------------------------------------------------- */

static void test_lid_with_outside_beyond_its_ring_reproduces_cubic(void **state)
{
    problem p;
    problem_make(&p, 90, 70, 1.0 / 30, s_lid, 3, f_monomial, 10);
    pde_grid_inpaint_params prm;
    prm = (pde_grid_inpaint_params){.op = PDE_GRID_BIHARMONIC};
    prm.flags = PDE_GRID_INPAINT_REFUSE_FREE;   /* three known rings: clamped everywhere */
    pde_grid_report rep;
    assert_ok(solve(&p, &prm, &rep));
    double err = problem_err(&p);
    print_message("  lid (%s): %d unknowns, %d levels, %d cycles, %.3f per cycle, err %.2e\n",
                  TEST_REAL_NAME, rep.n_unknown, rep.levels, rep.cycles, (double)rep.rate, err);
    assert_int_equal(rep.n_free, 0);
    assert_near(err, 0, PDE_REAL_IS_FLOAT ? 5e-3 : 1e-5);
    problem_free(&p);
}

static void test_region_covering_most_of_the_grid_is_solved(void **state)
{
    problem p;
    problem_make(&p, 97, 81, 1.0 / 40, s_sparse, 8, f_saddle, 0);
    pde_grid_inpaint_params prm;
    prm = (pde_grid_inpaint_params){.op = PDE_GRID_HARMONIC};
    pde_grid_report rep;
    assert_ok(solve(&p, &prm, &rep));
    print_message("  sparse knowns (%s): %d unknowns, %d cycles, %.3f per cycle\n",
                  TEST_REAL_NAME, rep.n_unknown, rep.cycles, (double)rep.rate);
    assert_true(rep.n_unknown > 97 * 81 * 9 / 10);
    assert_true(rep.cycles <= 12);
    prm = (pde_grid_inpaint_params){.op = PDE_GRID_BIHARMONIC};
    assert_ok(solve(&p, &prm, &rep));
    print_message("  sparse knowns, biharmonic (%s): %d cycles, %.3f per cycle\n",
                  TEST_REAL_NAME, rep.cycles, (double)rep.rate);
    assert_true(rep.cycles <= 20);
    problem_free(&p);
}

/* Zero fields are the defaults and NULL parameters are all of them: the same iterates,
 * bit for bit, as the documented defaults written out (biharmonic: tol 1e-6 / 1e-5, 40
 * cycles, 2 sweeps, W-cycles, PCG, cubic transfers). */
static void test_zero_and_null_parameters_are_the_documented_defaults(void **state)
{
    pde_grid_inpaint_params spelled = {
        .op = PDE_GRID_BIHARMONIC, .tol = PDE_REAL_IS_FLOAT ? PDE_R(1e-5) : PDE_R(1e-6),
        .max_cycles = 40, .sweeps = 2, .cycle = 2, .accel = PDE_GRID_PCG,
        .transfer = PDE_GRID_CUBIC, .flags = 0};
    pde_grid_inpaint_params zero = {0};
    const pde_grid_inpaint_params *ps[3] = {&spelled, &zero, NULL};
    pde_real *out[3];
    int cycles[3];
    size_t bytes[3];
    for (int t = 0; t < 3; t++) {
        problem p;
        problem_make(&p, 40, 36, 1.0 / 16, s_disc, 0, f_monomial, 10);
        pde_grid g = problem_grid(&p);
        bytes[t] = pde_grid_inpaint_workspace_size(&g, ps[t]);
        assert_true(bytes[t] > 0);
        pde_grid_report rep;
        assert_ok(solve(&p, (pde_grid_inpaint_params *)ps[t], &rep));
        cycles[t] = rep.cycles;
        out[t] = malloc(sizeof(pde_real) * 40 * 36);
        assert_non_null(out[t]);
        memcpy(out[t], p.data, sizeof(pde_real) * 40 * 36);
        problem_free(&p);
    }
    for (int t = 1; t < 3; t++) {
        assert_int_equal(bytes[t], bytes[0]);
        assert_int_equal(cycles[t], cycles[0]);
        assert_memory_equal(out[t], out[0], sizeof(pde_real) * 40 * 36);
    }
    /* and the harmonic's own defaults (1 sweep, V-cycles) differ from the biharmonic's */
    pde_grid_inpaint_params h0 = {.op = PDE_GRID_HARMONIC};
    pde_grid_inpaint_params h1 = {.op = PDE_GRID_HARMONIC, .sweeps = 1, .cycle = 1};
    problem a, b;
    problem_make(&a, 40, 36, 1.0 / 16, s_disc, 0, f_saddle, 0);
    problem_make(&b, 40, 36, 1.0 / 16, s_disc, 0, f_saddle, 0);
    pde_grid_report ra, rb;
    assert_ok(solve(&a, &h0, &ra));
    assert_ok(solve(&b, &h1, &rb));
    assert_int_equal(ra.cycles, rb.cycles);
    assert_memory_equal(a.data, b.data, sizeof(pde_real) * 40 * 36);
    problem_free(&a);
    problem_free(&b);
    for (int t = 0; t < 3; t++) {
        free(out[t]);
    }
    (void)state;
}

static void test_refusals_say_why_and_where_and_write_nothing(void **state)
{
    enum { W = 40, H = 30 };
    static pde_real d[W * H], d0[W * H];
    static uint8_t lab[W * H];
    for (int i = 0; i < W * H; i++) {
        d[i] = (pde_real)(0.01 * i);
        lab[i] = PDE_GRID_KNOWN;
    }
    pde_grid g = { d, W, H, W, 1, lab, W };
    pde_grid_inpaint_params prm;
    prm = (pde_grid_inpaint_params){.op = PDE_GRID_BIHARMONIC};
    static uint8_t ws[1 << 20];
    pde_grid_report rep;

    /* an island of unknowns enclosed by OUTSIDE: no unique solution */
    for (int y = 5; y < 15; y++) {
        for (int x = 5; x < 15; x++) {
            lab[y * W + x] = (x == 5 || x == 14 || y == 5 || y == 14) ? PDE_GRID_OUTSIDE
                                                                      : PDE_GRID_UNKNOWN;
        }
    }
    memcpy(d0, d, sizeof(d));
    assert_int_equal(pde_grid_inpaint(&g, &prm, ws, sizeof(ws), &rep), PDE_ESINGULAR);
    assert_int_equal(rep.why, PDE_GRID_WHY_NO_KNOWN);
    assert_in_range(rep.x, 6, 13);
    assert_in_range(rep.y, 6, 13);
    assert_memory_equal(d, d0, sizeof(d));

    /* the whole grid unknown */
    memset(lab, PDE_GRID_UNKNOWN, sizeof(lab));
    assert_int_equal(pde_grid_inpaint(&g, &prm, ws, sizeof(ws), &rep), PDE_ESINGULAR);
    assert_int_equal(rep.why, PDE_GRID_WHY_NO_KNOWN);

    /* a region touching the edge, with the free condition refused */
    memset(lab, PDE_GRID_KNOWN, sizeof(lab));
    for (int y = 0; y < 8; y++) {
        for (int x = 10; x < 20; x++) {
            lab[y * W + x] = PDE_GRID_UNKNOWN;
        }
    }
    prm.flags = PDE_GRID_INPAINT_REFUSE_FREE;
    assert_int_equal(pde_grid_inpaint(&g, &prm, ws, sizeof(ws), &rep), PDE_EUNSUP);
    assert_int_equal(rep.why, PDE_GRID_WHY_FREE);
    assert_in_range(rep.y, 0, 1);
    assert_memory_equal(d, d0, sizeof(d));
    prm.flags = 0;
    assert_ok(pde_grid_inpaint(&g, &prm, ws, sizeof(ws), &rep));   /* handled when allowed */
    assert_true(rep.n_free > 0);
    memcpy(d, d0, sizeof(d));

    /* a label byte out of range */
    lab[3 * W + 7] = 7;
    assert_int_equal(pde_grid_inpaint(&g, &prm, ws, sizeof(ws), &rep), PDE_EINVAL);
    assert_int_equal(rep.why, PDE_GRID_WHY_LABEL);
    assert_int_equal(rep.x, 7);
    assert_int_equal(rep.y, 3);
    lab[3 * W + 7] = PDE_GRID_KNOWN;

    /* a non-finite known sample, refused on request */
    d[20 * W + 30] = nan_r();
    prm.flags = PDE_GRID_INPAINT_REFUSE_NONFINITE;
    assert_int_equal(pde_grid_inpaint(&g, &prm, ws, sizeof(ws), &rep), PDE_EDOM);
    assert_int_equal(rep.why, PDE_GRID_WHY_NONFINITE);
    assert_int_equal(rep.x, 30);
    assert_int_equal(rep.y, 20);
    d[20 * W + 30] = d0[20 * W + 30];
    prm.flags = 0;

    /* a workspace too small */
    size_t need;
    need = pde_grid_inpaint_workspace_size(&g, &prm);
    assert_true(need > 64);
    assert_int_equal(pde_grid_inpaint(&g, &prm, ws, 64, &rep), PDE_ENOSPC);
    assert_int_equal(rep.why, PDE_GRID_WHY_WORKSPACE);

    /* bad arguments */
    pde_grid bad = g;
    bad.step = 0;
    assert_int_equal(pde_grid_inpaint(&bad, &prm, ws, sizeof(ws), &rep), PDE_EINVAL);
    assert_int_equal(pde_grid_inpaint_workspace_size(&bad, &prm), 0);
    pde_grid_inpaint_params bp = prm;
    bp.sweeps = 9;
    assert_int_equal(pde_grid_inpaint(&g, &bp, ws, sizeof(ws), &rep), PDE_EINVAL);
    assert_int_equal(rep.why, PDE_GRID_WHY_ARGUMENT);
    assert_int_equal(pde_grid_inpaint_workspace_size(&g, &bp), 0);
    bp = prm;
    bp.tol = PDE_R(-1);
    assert_int_equal(pde_grid_inpaint(&g, &bp, ws, sizeof(ws), &rep), PDE_EINVAL);
    bp = prm;
    bp.op = 7;
    assert_int_equal(pde_grid_inpaint(&g, &bp, ws, sizeof(ws), &rep), PDE_EINVAL);
    assert_memory_equal(d, d0, sizeof(d));

    /* nothing to solve: success, nothing written */
    memset(lab, PDE_GRID_KNOWN, sizeof(lab));
    need = pde_grid_inpaint_workspace_size(&g, &prm);
    assert_int_equal((long long)need, 0);
    assert_ok(pde_grid_inpaint(&g, &prm, NULL, 0, &rep));
    assert_int_equal(rep.n_unknown, 0);
    assert_memory_equal(d, d0, sizeof(d));
}

/* NaN samples among the clamping rings are filled with the rest. In the two inner rings
 * of four, every filled sample stays clamped, so the cubic is still reproduced; anywhere
 * (next to OUTSIDE too) they are filled with finite values. */
static void test_nonfinite_samples_in_the_clamping_ring_are_filled(void **state)
{
    for (int pass = 0; pass < 2; pass++) {
        problem p;
        problem_make(&p, 60, 52, 1.0 / 24, s_lid, 4, f_monomial, 10);
        uint32_t seed = 7;
        int nan_count = 0;
        for (int y = 0; y < p.h; y++) {
            for (int x = 0; x < p.w; x++) {
                int i = y * p.w + x;
                seed = seed * 1664525u + 1013904223u;
                int ring = lid_dist(x, y, p.w, p.h);
                int eligible = p.lab[i] == PDE_GRID_KNOWN && (pass == 1 || ring <= 2);
                if (eligible && (seed >> 24) < 40) {
                    p.data[i] = nan_r();
                    nan_count++;
                }
            }
        }
        pde_grid_inpaint_params prm;
        prm = (pde_grid_inpaint_params){.op = PDE_GRID_BIHARMONIC};
        pde_grid_report rep;
        assert_ok(solve(&p, &prm, &rep));
        assert_int_equal(rep.n_promoted, nan_count);
        double worst = 0;
        for (int i = 0; i < p.w * p.h; i++) {
            if (p.lab[i] != PDE_GRID_OUTSIDE) {
                assert_true(isfinite((double)p.data[i]));
                double e = fabs((double)p.data[i] - p.exact[i]);
                worst = e > worst ? e : worst;
            }
        }
        print_message("  NaN in %s (%s): %d promoted, %d free, %d cycles, max error %.2e\n",
                      pass == 0 ? "inner rings" : "any ring", TEST_REAL_NAME, rep.n_promoted,
                      rep.n_free, rep.cycles, worst);
        if (pass == 0) {
            assert_int_equal(rep.n_free, 0);
            assert_near(worst, 0, PDE_REAL_IS_FLOAT ? 5e-3 : 1e-5);
        }
        problem_free(&p);
    }
}

/* Interleaved X, Y, Z (step 3): only the chosen channel of the unknowns is written, and
 * nothing around the buffers. */
static void test_inpaint_writes_only_the_unknowns_of_its_channel(void **state)
{
    enum { W = 37, H = 29, GUARD = 64 };
    const int stride = 3 * W + 5;
    size_t n = (size_t)stride * H;
    pde_real *buf = malloc(sizeof(pde_real) * (n + 2 * GUARD));
    uint8_t *lab = malloc((size_t)(W + 3) * H + 2 * GUARD);
    assert_non_null(buf);
    assert_non_null(lab);
    for (size_t i = 0; i < n + 2 * GUARD; i++) {
        buf[i] = (pde_real)(1000.0 + (double)i);
    }
    memset(lab, 0xA5, (size_t)(W + 3) * H + 2 * GUARD);
    pde_real *xyz = buf + GUARD;
    uint8_t *lb = lab + GUARD;
    for (int y = 0; y < H; y++) {
        for (int x = 0; x < W; x++) {
            double u = x * 0.05, v = y * 0.05;
            lb[y * (W + 3) + x] = s_disc(x, y, W, H, 0) == PDE_GRID_UNKNOWN ? PDE_GRID_UNKNOWN : PDE_GRID_KNOWN;
            for (int c = 0; c < 3; c++) {
                xyz[y * stride + 3 * x + c] = (pde_real)(c == 2 ? u * u * v : 1000.0 + c);
            }
        }
    }
    pde_real *copy = malloc(sizeof(pde_real) * (n + 2 * GUARD));
    memcpy(copy, buf, sizeof(pde_real) * (n + 2 * GUARD));
    uint8_t *lcopy = malloc((size_t)(W + 3) * H + 2 * GUARD);
    memcpy(lcopy, lab, (size_t)(W + 3) * H + 2 * GUARD);
    pde_grid g = { xyz + 2, W, H, stride, 3, lb, W + 3 };
    pde_grid_inpaint_params prm;
    prm = (pde_grid_inpaint_params){.op = PDE_GRID_BIHARMONIC};
    size_t bytes;
    bytes = pde_grid_inpaint_workspace_size(&g, &prm);
    uint8_t *ws = malloc(bytes + GUARD);
    memset(ws + bytes, 0x5A, GUARD);
    pde_grid_report rep;
    assert_ok(pde_grid_inpaint(&g, &prm, ws, bytes, &rep));
    for (int k = 0; k < GUARD; k++) {
        assert_int_equal(ws[bytes + k], 0x5A);
    }
    assert_memory_equal(lab, lcopy, (size_t)(W + 3) * H + 2 * GUARD);
    int changed = 0;
    for (size_t i = 0; i < n + 2 * GUARD; i++) {
        long long off = (long long)i - GUARD;
        int inside = off >= 0 && off < (long long)n;
        int y = inside ? (int)(off / stride) : -1, r = inside ? (int)(off % stride) : -1;
        int x = r / 3, c = r % 3;
        int mine = inside && r < 3 * W && c == 2 && lb[y * (W + 3) + x] == PDE_GRID_UNKNOWN;
        if (!mine && buf[i] != copy[i]) {
            fail_msg("element %lld (x %d, y %d, channel %d) written: %g, was %g", off, x, y, c,
                     (double)buf[i], (double)copy[i]);
        }
        changed += mine;
    }
    assert_int_equal(changed, rep.n_unknown);
    free(ws);
    free(copy);
    free(lcopy);
    free(buf);
    free(lab);
}

/* ---- smoothing ------------------------------------------------------------------------------ */

static void test_biharmonic_smoothing_keeps_cubics_and_damps_noise(void **state)
{
    problem p;
    problem_make(&p, 40, 36, 1.0 / 16, s_disc, 0, f_monomial, 10);
    pde_grid g = problem_grid(&p);
    for (int i = 0; i < p.w * p.h; i++) {
        p.data[i] = (pde_real)p.exact[i];
    }
    size_t bytes = pde_grid_smooth_workspace_size(p.w);
    uint8_t *ws = malloc(bytes + 32);
    memset(ws + bytes, 0x77, 32);
    assert_ok(pde_grid_smooth(&g, PDE_GRID_BIHARMONIC, (pde_real)0.5, 20, ws, bytes));
    double err = problem_err(&p);
    print_message("  smoothing a cubic (%s): moved by %.2e\n", TEST_REAL_NAME, err);
    assert_near(err, 0, PDE_REAL_IS_FLOAT ? 1e-4 : 1e-11);
    /* noise on the unknowns decays, the known samples stay */
    uint32_t seed = 3;
    double before = 0;
    for (int i = 0; i < p.w * p.h; i++) {
        if (p.lab[i] == PDE_GRID_UNKNOWN) {
            seed = seed * 1664525u + 1013904223u;
            double nz = ((double)(seed >> 8) / 16777216.0 - 0.5) * 0.2;
            p.data[i] = (pde_real)(p.exact[i] + nz);
            before = fabs(nz) > before ? fabs(nz) : before;
        }
    }
    pde_real *known = malloc(sizeof(pde_real) * (size_t)(p.w * p.h));
    memcpy(known, p.data, sizeof(pde_real) * (size_t)(p.w * p.h));
    assert_ok(pde_grid_smooth(&g, PDE_GRID_BIHARMONIC, (pde_real)0.5, 30, ws, bytes));
    double after = problem_err(&p);
    print_message("  smoothing noise (%s): max deviation %.3f -> %.3f after 30 steps\n",
                  TEST_REAL_NAME, before, after);
    assert_true(after < 0.5 * before);
    for (int i = 0; i < p.w * p.h; i++) {
        if (p.lab[i] != PDE_GRID_UNKNOWN) {
            assert_true(p.data[i] == known[i]);
        }
    }
    for (int k = 0; k < 32; k++) {
        assert_int_equal(ws[bytes + k], 0x77);
    }
    free(known);
    free(ws);
    problem_free(&p);
}

/* On a ragged region with OUTSIDE holes and the grid's edges, the update with omega just
 * under 0.625 never grows the deviation; at 0.625 it is refused. */
static void test_smoothing_is_stable_below_the_damping_limit_on_ragged_regions(void **state)
{
    enum { W = 33, H = 27 };
    static pde_real d[W * H];
    static uint8_t lab[W * H];
    uint32_t seed = 11;
    double m0 = 0;
    for (int i = 0; i < W * H; i++) {
        seed = seed * 1664525u + 1013904223u;
        unsigned r = seed >> 28;
        lab[i] = r < 2 ? PDE_GRID_OUTSIDE : (r < 3 ? PDE_GRID_KNOWN : PDE_GRID_UNKNOWN);
        d[i] = lab[i] == PDE_GRID_KNOWN ? (pde_real)0 : (pde_real)((i % 7) - 3);
        if (lab[i] == PDE_GRID_UNKNOWN && fabs((double)d[i]) > m0) {
            m0 = fabs((double)d[i]);
        }
    }
    pde_grid g = { d, W, H, W, 1, lab, W };
    static uint8_t ws[4096];
    assert_true(pde_grid_smooth_workspace_size(W) <= sizeof(ws));
    assert_int_equal(pde_grid_smooth(&g, PDE_GRID_BIHARMONIC, (pde_real)0.625, 1, ws, sizeof(ws)),
                     PDE_EINVAL);
    assert_int_equal(pde_grid_smooth(&g, PDE_GRID_HARMONIC, (pde_real)1.01, 1, ws, sizeof(ws)),
                     PDE_EINVAL);
    assert_int_equal(pde_grid_smooth(&g, PDE_GRID_BIHARMONIC, (pde_real)0.5, 1, ws, 16),
                     PDE_ENOSPC);
    double energy0 = 0, energy = 0;
    for (int i = 0; i < W * H; i++) {
        energy0 += lab[i] == PDE_GRID_UNKNOWN ? (double)d[i] * (double)d[i] : 0;
    }
    assert_ok(pde_grid_smooth(&g, PDE_GRID_BIHARMONIC, (pde_real)0.62, 400, ws, sizeof(ws)));
    for (int i = 0; i < W * H; i++) {
        energy += lab[i] == PDE_GRID_UNKNOWN ? (double)d[i] * (double)d[i] : 0;
        if (lab[i] != PDE_GRID_OUTSIDE) {
            assert_true(isfinite((double)d[i]));
        }
    }
    print_message("  ragged region (%s): sum of squares %.1f -> %.3g after 400 steps at 0.62\n",
                  TEST_REAL_NAME, energy0, energy);
    assert_true(energy < energy0);
}

static void test_harmonic_smoothing_moves_towards_the_neighbour_mean(void **state)
{
    enum { W = 5, H = 5 };
    pde_real d[W * H];
    uint8_t lab[W * H];
    for (int i = 0; i < W * H; i++) {
        d[i] = (pde_real)1;
        lab[i] = PDE_GRID_KNOWN;
    }
    d[12] = (pde_real)5;
    lab[12] = PDE_GRID_UNKNOWN;
    lab[13] = PDE_GRID_OUTSIDE;   /* dropped: the mean is over 3 neighbours */
    d[13] = nan_r();   /* never read */
    pde_grid g = { d, W, H, W, 1, lab, W };
    uint8_t ws[1024];
    assert_true(pde_grid_smooth_workspace_size(W) <= sizeof(ws));
    assert_ok(pde_grid_smooth(&g, PDE_GRID_HARMONIC, (pde_real)0.5, 1, ws, sizeof(ws)));
    assert_near(d[12], 5 + 0.5 * (1 - 5), 1e-6);
    /* a NaN that the update would read is refused before anything is written */
    lab[13] = PDE_GRID_KNOWN;
    d[12] = (pde_real)5;
    assert_int_equal(pde_grid_smooth(&g, PDE_GRID_HARMONIC, (pde_real)0.5, 1, ws, sizeof(ws)),
                     PDE_EDOM);
    assert_true(d[12] == (pde_real)5);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_harmonic_inpaint_reproduces_saddle_on_l_shape_with_island),
        cmocka_unit_test(test_biharmonic_inpaint_reproduces_every_cubic),
        cmocka_unit_test(test_biharmonic_inpaint_converges_to_r2logr_at_second_order),
        cmocka_unit_test(test_biharmonic_pcg_cycle_count_is_bounded_across_sizes),
        cmocka_unit_test(test_biharmonic_w_cycle_count_is_bounded_across_sizes),
        cmocka_unit_test(test_harmonic_cycle_count_is_bounded_across_sizes),
        cmocka_unit_test(test_region_touching_three_edges_converges_in_bounded_cycles),
        cmocka_unit_test(test_lid_with_outside_beyond_its_ring_reproduces_cubic),
        cmocka_unit_test(test_region_covering_most_of_the_grid_is_solved),
        cmocka_unit_test(test_zero_and_null_parameters_are_the_documented_defaults),
        cmocka_unit_test(test_refusals_say_why_and_where_and_write_nothing),
        cmocka_unit_test(test_nonfinite_samples_in_the_clamping_ring_are_filled),
        cmocka_unit_test(test_inpaint_writes_only_the_unknowns_of_its_channel),
        cmocka_unit_test(test_biharmonic_smoothing_keeps_cubics_and_damps_noise),
        cmocka_unit_test(test_smoothing_is_stable_below_the_damping_limit_on_ragged_regions),
        cmocka_unit_test(test_harmonic_smoothing_moves_towards_the_neighbour_mean),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
