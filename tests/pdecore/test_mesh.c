/* pdecore/mesh: Delaunay triangulation (checked with the test's own exact arithmetic),
 * the umbrella operators, smoothing, hole filling and the terrain example. Runs on the
 * host (double and float pdecore) and, smaller, on QEMU Cortex-M4F (TESTKIT_MINI). */
#include "testkit.h"
#include <stdlib.h>
#include <string.h>
#include "pdecore/mesh.h"

#ifdef TESTKIT_MINI
#define BIG_N 2000          /* random points */
#define GRID_M 30           /* regular grid side */
#define HEX_M 24            /* hexagonal lattice side */
#else
#define BIG_N 100000
#define GRID_M 200
#define HEX_M 64
#endif

#if defined(PDE_REAL_FLOAT)
#define REAL_EPS 1.1920929e-07
#else
#define REAL_EPS 2.220446049250313e-16
#endif

/* ---- the test's exact arithmetic (independent of the library's) ------------------------ */

#if defined(__SIZEOF_INT128__)
typedef __int128 big;
#define BIG_COORD_LIMIT ((int64_t)1 << 31)   /* snapped coordinates are fine */
#else
typedef int64_t big;                          /* exact only for small coordinates */
#define BIG_COORD_LIMIT ((int64_t)1 << 12)
#endif

static int sgn_big(big v) { return (v > 0) - (v < 0); }

static big orient_t(const int64_t *x, const int64_t *y, int a, int b, int c)
{
    return (big)(x[b] - x[a]) * (big)(y[c] - y[a]) - (big)(y[b] - y[a]) * (big)(x[c] - x[a]);
}

/* the 4x4 lifted determinant expanded along the lift column, by a different route
 * from the library's: cofactors of the translated 3x3 */
static int incircle_t(const int64_t *x, const int64_t *y, int a, int b, int c, int d)
{
    big ax = x[a] - x[d], ay = y[a] - y[d];
    big bx = x[b] - x[d], by = y[b] - y[d];
    big cx = x[c] - x[d], cy = y[c] - y[d];
    big al = ax * ax + ay * ay, bl = bx * bx + by * by, cl = cx * cx + cy * cy;
    big det = ax * (by * cl - bl * cy) - ay * (bx * cl - bl * cx) + al * (bx * cy - by * cx);
    return sgn_big(det);
}

/* ---- helpers ---------------------------------------------------------------------------- */

static uint64_t rng_state;
static void rng_seed(uint64_t s) { rng_state = s * 0x9E3779B97F4A7C15ull + 1u; }
static uint64_t rng_u64(void)
{
    uint64_t z = (rng_state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}
static double rng_unit(void) { return (double)(rng_u64() >> 11) / 9007199254740992.0; }
static int rng_int(int n) { return (int)(rng_u64() % (uint64_t)n); }
static double rng_gauss(void)
{
    double u = rng_unit() + 1e-300, v = rng_unit();
    return sqrt(-2.0 * log(u)) * cos(6.283185307179586 * v);
}

/* buffers with guard bytes on both sides */
#define GUARD 64
#define GUARD_BYTE 0xA5
typedef struct gbuf {
    uint8_t *raw;
    size_t n;
    void *p;
} gbuf;

static void *galloc(gbuf *g, size_t n)
{
    g->n = n;
    g->raw = malloc(n + 2 * GUARD);
    assert_non_null(g->raw);
    memset(g->raw, GUARD_BYTE, n + 2 * GUARD);
    g->p = g->raw + GUARD;
    return g->p;
}

static void gcheck(const gbuf *g, const char *what)
{
    for (size_t i = 0; i < GUARD; i++) {
        if (g->raw[i] != GUARD_BYTE) {
            fail_msg("%s: guard byte %d before the buffer overwritten", what, (int)(GUARD - i));
        }
        if (g->raw[GUARD + g->n + i] != GUARD_BYTE) {
            fail_msg("%s: guard byte %d after the buffer overwritten", what, (int)i);
        }
    }
}

static void gfree(gbuf *g)
{
    free(g->raw);
    g->raw = NULL;
}

typedef struct dres {
    int n, rc;
    int32_t *tri, *adj, *vmap;
    pde_mesh_delaunay_info info;
    gbuf gt, ga, gv, gw;
} dres;

/* pde_mesh_delaunay with every buffer guarded and sized exactly as the queries say */
static int run_delaunay(const pde_real *x, const pde_real *y, int stride, int n, dres *r)
{
    memset(r, 0, sizeof *r);
    r->n = n;
    int cap = pde_mesh_delaunay_capacity(n);
    size_t wsz = pde_mesh_delaunay_workspace_size(n);
    assert_true(cap > 0 && wsz > 0);
    r->tri = galloc(&r->gt, (size_t)cap * 3 * sizeof(int32_t));
    r->adj = galloc(&r->ga, (size_t)cap * 3 * sizeof(int32_t));
    r->vmap = galloc(&r->gv, (size_t)n * sizeof(int32_t));
    void *ws = galloc(&r->gw, wsz);
    r->rc = pde_mesh_delaunay(x, y, stride, n, r->tri, r->adj, cap, r->vmap, ws, wsz, &r->info);
    gcheck(&r->gt, "tri");
    gcheck(&r->ga, "adj");
    gcheck(&r->gv, "vmap");
    gcheck(&r->gw, "workspace");
    gfree(&r->gw);
    return r->rc;
}

static void dres_free(dres *r)
{
    gfree(&r->gt);
    gfree(&r->ga);
    gfree(&r->gv);
}

/* the snapped coordinates, reproduced from the documented rule and the reported snap */
#if defined(__SIZEOF_INT128__)
static void snapped(const pde_real *x, const pde_real *y, int stride, int n,
                    const pde_mesh_delaunay_info *info, int64_t *sx, int64_t *sy)
{
    for (int i = 0; i < n; i++) {
        sx[i] = llround(ldexp((double)x[(size_t)i * stride], info->snap_exp)) - info->snap_ox;
        sy[i] = llround(ldexp((double)y[(size_t)i * stride], info->snap_exp)) - info->snap_oy;
    }
}
#endif

static inline int nxt(int h) { return h % 3 == 2 ? h - 2 : h + 1; }

/* Everything a Delaunay triangulation of the points (cx, cy) must satisfy, checked
 * exactly: valid vertices, positive orientation, consistent adjacency, Euler's
 * relation, the hull a closed convex cycle whose area equals the triangles' total,
 * every kept vertex used, duplicates mapped to equal points, every interior edge
 * locally Delaunay (hence the triangulation Delaunay). brute: also test every
 * triangle's circumcircle against every point. Returns the number of triangles. */
static int check_delaunay(const dres *r, const int64_t *cx, const int64_t *cy, bool brute)
{
    int n = r->n, nt = r->info.ntri;
    const int32_t *tri = r->tri, *adj = r->adj, *vmap = r->vmap;
    assert_int_equal(r->rc, 0);
    assert_int_equal(r->info.dim, 2);
    for (int i = 0; i < n; i++) {
        if (cx[i] < 0 || cy[i] < 0 || cx[i] > BIG_COORD_LIMIT || cy[i] > BIG_COORD_LIMIT) {
            fail_msg("test bug: check coordinate (%lld, %lld) outside the exact range",
                     (long long)cx[i], (long long)cy[i]);
        }
    }
    /* vertices and duplicates */
    int nkept = 0;
    for (int i = 0; i < n; i++) {
        int v = vmap[i];
        if (v < 0 || v >= n || vmap[v] != v) {
            fail_msg("vmap[%d] = %d is not a kept vertex", i, v);
        }
        if (cx[v] != cx[i] || cy[v] != cy[i]) {
            fail_msg("point %d mapped onto %d at a different position", i, v);
        }
        nkept += v == i;
    }
    assert_int_equal(nkept, r->info.nverts);
    if (nt != 2 * r->info.nverts - r->info.nhull - 2) {
        fail_msg("Euler: %d triangles, expected 2 V - h - 2 = %d (V = %d, h = %d)", nt,
                 2 * r->info.nverts - r->info.nhull - 2, r->info.nverts, r->info.nhull);
    }
    uint8_t *used = calloc((size_t)n, 1);
    int32_t *hull_next = malloc((size_t)n * sizeof(int32_t));
    for (int i = 0; i < n; i++) {
        hull_next[i] = -1;
    }
    int nhull_edges = 0;
    big area2 = 0;
    long edges = 0;
    for (int t = 0; t < nt; t++) {
        const int32_t *v = tri + 3 * t;
        for (int k = 0; k < 3; k++) {
            if (v[k] < 0 || v[k] >= n || vmap[v[k]] != v[k]) {
                fail_msg("triangle %d has vertex %d, not a kept point", t, (int)v[k]);
            }
            used[v[k]] = 1;
        }
        big o = orient_t(cx, cy, v[0], v[1], v[2]);
        if (o <= 0) {
            fail_msg("triangle %d (%d %d %d) is not counter-clockwise (orientation sign %d)",
                     t, (int)v[0], (int)v[1], (int)v[2], sgn_big(o));
        }
        area2 += o;
        for (int k = 0; k < 3; k++) {
            int h = 3 * t + k, a = adj[h];
            if (a < 0) {
                if (a != -1) {
                    fail_msg("adj[%d] = %d", h, a);
                }
                nhull_edges++;
                edges++;
                if (hull_next[tri[h]] != -1) {
                    fail_msg("vertex %d starts two hull edges", (int)tri[h]);
                }
                hull_next[tri[h]] = tri[nxt(h)];
                continue;
            }
            if (a >= 3 * nt || adj[a] != h) {
                fail_msg("adjacency not symmetric at half-edge %d (adj %d)", h, a);
            }
            if (tri[a] != tri[nxt(h)] || tri[nxt(a)] != tri[h]) {
                fail_msg("half-edges %d and %d do not join the same vertices", h, a);
            }
            edges += a > h;
            int d = tri[nxt(nxt(a))];
            if (incircle_t(cx, cy, v[0], v[1], v[2], d) > 0) {
                fail_msg("edge %d-%d not locally Delaunay: vertex %d inside the circle of "
                         "triangle %d", (int)tri[h], (int)tri[nxt(h)], d, t);
            }
        }
    }
    int nused = 0;
    for (int i = 0; i < n; i++) {
        nused += used[i];
    }
    if (nused != r->info.nverts) {
        fail_msg("%d vertices used by triangles, expected every kept point (%d)", nused,
                 r->info.nverts);
    }
    if (nhull_edges != r->info.nhull) {
        fail_msg("%d hull edges found, info says %d", nhull_edges, r->info.nhull);
    }
    /* V - E + F = 1 over the triangles (2 with the outer face) */
    if ((long)r->info.nverts - edges + nt != 1) {
        fail_msg("Euler characteristic V - E + F = %ld, expected 1",
                 (long)r->info.nverts - edges + nt);
    }
    /* the hull: one cycle, turning left or straight everywhere, enclosing the triangles */
    int h0 = tri[0];
    while (hull_next[h0] < 0) {
        h0 = (h0 + 1) % n;
    }
    int cur = h0, steps = 0;
    big hull_area2 = 0;
    do {
        int nx = hull_next[cur];
        if (nx < 0) {
            fail_msg("hull chain broken at vertex %d", cur);
        }
        int nn = hull_next[nx];
        if (nn < 0) {
            fail_msg("hull chain broken at vertex %d", nx);
        }
        if (orient_t(cx, cy, cur, nx, nn) < 0) {
            fail_msg("hull turns right at vertex %d: not convex", nx);
        }
        hull_area2 += (big)cx[cur] * cy[nx] - (big)cx[nx] * cy[cur];
        cur = nx;
        steps++;
    } while (cur != h0 && steps <= nhull_edges);
    if (steps != nhull_edges) {
        fail_msg("hull cycle has %d edges, %d hull edges in all", steps, nhull_edges);
    }
    if (hull_area2 != area2) {
        fail_msg("triangles cover twice-area %.17g, the hull %.17g", (double)area2,
                 (double)hull_area2);
    }
    if (brute) {
        for (int t = 0; t < nt; t++) {
            const int32_t *v = tri + 3 * t;
            for (int i = 0; i < n; i++) {
                if (incircle_t(cx, cy, v[0], v[1], v[2], i) > 0) {
                    fail_msg("point %d strictly inside the circumcircle of triangle %d", i, t);
                }
            }
        }
    }
    free(used);
    free(hull_next);
    return nt;
}

static int64_t *lattice_coords(const pde_real *p, int n, int stride)
{
    int64_t *c = malloc((size_t)n * sizeof(int64_t));
    for (int i = 0; i < n; i++) {
        c[i] = (int64_t)p[(size_t)i * stride];
    }
    return c;
}

/* ---- predicates ---------------------------------------------------------------------- */

/* integer points of x^2 + y^2 = R^2 from a Pythagorean triple and its symmetries; on
 * a circle centred far from the origin so that the full 2^30 range is exercised */
static void test_predicates_are_exact_at_full_range(void **state)
{
    /* m, n ~ 2^13.8: R = m^2 + n^2 ~ 2^28.6 */
    const int64_t m = 15000, k = 7001;
    const int64_t px = m * m - k * k, py = 2 * m * k, R = m * m + k * k;
    const int64_t cxc = 536870912, cyc = 536870912; /* 2^29 */
    assert_true(R < cxc);
    int64_t ring[8][2] = { { px, py }, { -py, px }, { -px, -py }, { py, -px },
                           { py, px }, { -px, py }, { -py, -px }, { px, -py } };
    int32_t p[8][2];
    for (int i = 0; i < 8; i++) {
        p[i][0] = (int32_t)(cxc + ring[i][0]);
        p[i][1] = (int32_t)(cyc + ring[i][1]);
    }
    /* p0, p1, p2 counter-clockwise (90 degree steps), p4 ... p7 on the same circle */
    assert_int_equal(pde_mesh_orient(p[0], p[1], p[2]), 1);
    assert_int_equal(pde_mesh_orient(p[0], p[2], p[1]), -1);
    for (int d = 3; d < 8; d++) {
        if (pde_mesh_incircle(p[0], p[1], p[2], p[d]) != 0) {
            fail_msg("cocircular point %d: in-circle sign %d, expected 0", d,
                     pde_mesh_incircle(p[0], p[1], p[2], p[d]));
        }
        /* one unit outward along the axis of the larger component leaves the circle,
         * one unit inward enters it */
        int ax = llabs(ring[d][0]) >= llabs(ring[d][1]) ? 0 : 1;
        int s = ring[d][ax] > 0 ? 1 : -1;
        int32_t q[2] = { p[d][0], p[d][1] };
        q[ax] += s;
        assert_int_equal(pde_mesh_incircle(p[0], p[1], p[2], q), -1);
        q[ax] -= 2 * s;
        assert_int_equal(pde_mesh_incircle(p[0], p[1], p[2], q), 1);
        assert_int_equal(pde_mesh_incircle(p[0], p[2], p[1], q), -1);
    }
    /* exactly collinear points far apart, and one unit off the line */
    int32_t a[2] = { 3, 7 }, b[2] = { 3 + 357913941, 7 + 357913940 };
    int32_t c[2] = { 3 + 3 * 357913941, 7 + 3 * 357913940 };
    assert_int_equal(pde_mesh_orient(a, b, c), 0);
    c[1] += 1;
    assert_int_equal(pde_mesh_orient(a, b, c), 1);
    c[1] -= 2;
    assert_int_equal(pde_mesh_orient(a, b, c), -1);
    /* scale invariance at the top of the range: every quadruple of the lattice
     * {0, 2^29, 2^30}^2 has the signs of the same quadruple of {0, 1, 2}^2 (products
     * there have many trailing zero bits, a classic carry trap) */
    int64_t sx[9], sy[9];
    for (int i = 0; i < 9; i++) {
        sx[i] = i % 3;
        sy[i] = i / 3;
    }
    for (int q = 0; q < 9 * 9 * 9 * 9; q++) {
        int ia = q % 9, ib = q / 9 % 9, ic = q / 81 % 9, id = q / 729;
        int32_t A[2] = { (int32_t)(sx[ia] << 29), (int32_t)(sy[ia] << 29) };
        int32_t B[2] = { (int32_t)(sx[ib] << 29), (int32_t)(sy[ib] << 29) };
        int32_t C[2] = { (int32_t)(sx[ic] << 29), (int32_t)(sy[ic] << 29) };
        int32_t D[2] = { (int32_t)(sx[id] << 29), (int32_t)(sy[id] << 29) };
        int eo = sgn_big(orient_t(sx, sy, ia, ib, ic)), ei = incircle_t(sx, sy, ia, ib, ic, id);
        if (pde_mesh_orient(A, B, C) != eo || pde_mesh_incircle(A, B, C, D) != ei) {
            fail_msg("lattice quadruple %d %d %d %d: orient %d incircle %d, expected %d %d", ia,
                     ib, ic, id, pde_mesh_orient(A, B, C), pde_mesh_incircle(A, B, C, D), eo, ei);
        }
    }
#if defined(__SIZEOF_INT128__)
    /* random near-degenerate quadruples against the test's arithmetic */
    rng_seed(11);
    int64_t X[4], Y[4];
    for (int it = 0; it < 200000; it++) {
        for (int i = 0; i < 3; i++) {
            X[i] = rng_int(1 << 30);
            Y[i] = rng_int(1 << 30);
        }
        /* d near the midpoint of a and b: close to the line and to the circle of abc */
        X[3] = (X[0] + X[1]) / 2 + rng_int(5) - 2;
        Y[3] = (Y[0] + Y[1]) / 2 + rng_int(5) - 2;
        int32_t A[2] = { (int32_t)X[0], (int32_t)Y[0] }, B[2] = { (int32_t)X[1], (int32_t)Y[1] };
        int32_t C[2] = { (int32_t)X[2], (int32_t)Y[2] }, D[2] = { (int32_t)X[3], (int32_t)Y[3] };
        int e1 = sgn_big(orient_t(X, Y, 0, 1, 3));
        if (pde_mesh_orient(A, B, D) != e1) {
            fail_msg("orient sign %d, expected %d", pde_mesh_orient(A, B, D), e1);
        }
        int e2 = incircle_t(X, Y, 0, 1, 2, 3);
        if (pde_mesh_incircle(A, B, C, D) != e2) {
            fail_msg("incircle sign %d, expected %d", pde_mesh_incircle(A, B, C, D), e2);
        }
    }
#endif
}

/* ---- Delaunay: random sets ----------------------------------------------------------- */

static void test_delaunay_random_lattice_points_are_delaunay(void **state)
{
    /* random points of a 2^k lattice (with the duplicates that brings), checked exactly
     * on the input integers: the snap is a power-of-two scaling there */
    const int n = BIG_N;
    const int side = BIG_COORD_LIMIT >= ((int64_t)1 << 20) ? 1 << 20 : 1 << 12;
    pde_real *xy = malloc((size_t)n * 2 * sizeof(pde_real));
    rng_seed(1);
    for (int i = 0; i < n; i++) {
        xy[2 * i] = (pde_real)rng_int(side);
        xy[2 * i + 1] = (pde_real)rng_int(side);
    }
    dres r;
    assert_ok(run_delaunay(xy, xy + 1, 2, n, &r));
    int64_t *cx = lattice_coords(xy, n, 2), *cy = lattice_coords(xy + 1, n, 2);
    int nt = check_delaunay(&r, cx, cy, false);
    print_message("  %d lattice points (%s): %d triangles, %d hull edges, %d distinct\n", n,
                  TEST_REAL_NAME, nt, r.info.nhull, r.info.nverts);
    dres_free(&r);
    free(cx);
    free(cy);
    free(xy);
}

static void test_delaunay_random_real_points_are_delaunay(void **state)
{
#if !defined(__SIZEOF_INT128__)
    skip(); /* checked on the snapped coordinates, which need 128-bit test arithmetic */
#else
    const int n = BIG_N;
    pde_real *x = malloc((size_t)n * sizeof(pde_real)), *y = malloc((size_t)n * sizeof(pde_real));
    rng_seed(2);
    for (int i = 0; i < n; i++) {
        x[i] = (pde_real)(-3.7 + 10.0 * rng_unit());
        y[i] = (pde_real)(1e3 + 2.5 * rng_unit());
    }
    dres r;
    assert_ok(run_delaunay(x, y, 1, n, &r));
    int64_t *cx = malloc((size_t)n * sizeof(int64_t)), *cy = malloc((size_t)n * sizeof(int64_t));
    snapped(x, y, 1, n, &r.info, cx, cy);
    check_delaunay(&r, cx, cy, false);
    dres_free(&r);
    /* a smaller set against every circumcircle */
    assert_ok(run_delaunay(x, y, 1, 700, &r));
    snapped(x, y, 1, 700, &r.info, cx, cy);
    check_delaunay(&r, cx, cy, true);
    dres_free(&r);
    free(cx);
    free(cy);
    free(x);
    free(y);
#endif
}

static void test_delaunay_small_sets_pass_the_global_empty_circle_test(void **state)
{
    for (int trial = 0; trial < 20; trial++) {
        rng_seed(100 + (uint64_t)trial);
        int n = 3 + rng_int(300);
        int side = 1 << (2 + rng_int(10)); /* from very coarse (many duplicates) to fine */
        pde_real *xy = malloc((size_t)n * 2 * sizeof(pde_real));
        for (int i = 0; i < n; i++) {
            xy[2 * i] = (pde_real)rng_int(side);
            xy[2 * i + 1] = (pde_real)rng_int(side);
        }
        dres r;
        int rc = run_delaunay(xy, xy + 1, 2, n, &r);
        if (rc == PDE_EDEGEN) {
            dres_free(&r);
            free(xy);
            continue;
        }
        int64_t *cx = lattice_coords(xy, n, 2), *cy = lattice_coords(xy + 1, n, 2);
        check_delaunay(&r, cx, cy, true);
        dres_free(&r);
        free(cx);
        free(cy);
        free(xy);
    }
}

/* ---- Delaunay: degenerate sets ---------------------------------------------------------- */

static void test_delaunay_regular_grid_gives_right_triangles(void **state)
{
    const int m = GRID_M, n = m * m;
    pde_real *xy = malloc((size_t)n * 2 * sizeof(pde_real));
    int *perm = malloc((size_t)n * sizeof(int));
    for (int i = 0; i < n; i++) {
        perm[i] = i;
    }
    rng_seed(3);
    for (int i = n - 1; i > 0; i--) {
        int j = rng_int(i + 1), t = perm[i];
        perm[i] = perm[j];
        perm[j] = t;
    }
    for (int i = 0; i < n; i++) {
        xy[2 * i] = (pde_real)(perm[i] % m);
        xy[2 * i + 1] = (pde_real)(perm[i] / m);
    }
    dres r;
    assert_ok(run_delaunay(xy, xy + 1, 2, n, &r));
    int64_t *cx = lattice_coords(xy, n, 2), *cy = lattice_coords(xy + 1, n, 2);
    int nt = check_delaunay(&r, cx, cy, m <= 30);
    assert_int_equal(nt, 2 * (m - 1) * (m - 1));
    assert_int_equal(r.info.nhull, 4 * (m - 1));
    assert_int_equal(r.info.nverts, n);
    for (int t = 0; t < nt; t++) {
        big o = orient_t(cx, cy, r.tri[3 * t], r.tri[3 * t + 1], r.tri[3 * t + 2]);
        if (o != 1) {
            fail_msg("triangle %d has twice-area %lld, expected 1 (half a grid cell)", t,
                     (long long)o);
        }
    }
    dres_free(&r);
    free(cx);
    free(cy);
    free(perm);
    free(xy);
}

static void test_delaunay_refuses_collinear_and_coincident_points(void **state)
{
    const int n = 500;
    pde_real *x = malloc((size_t)n * sizeof(pde_real)), *y = malloc((size_t)n * sizeof(pde_real));
    int cap = pde_mesh_delaunay_capacity(n);
    size_t wsz = pde_mesh_delaunay_workspace_size(n);
    int32_t *tri = malloc((size_t)cap * 3 * sizeof(int32_t));
    int32_t *adj = malloc((size_t)cap * 3 * sizeof(int32_t));
    int32_t *vmap = malloc((size_t)n * sizeof(int32_t));
    void *ws = malloc(wsz);
    for (int kind = 0; kind < 4; kind++) {
        rng_seed(4 + (uint64_t)kind);
        for (int i = 0; i < n; i++) {
            int k = rng_int(100000);
            switch (kind) {
            case 0: x[i] = (pde_real)k; y[i] = (pde_real)(3 * k + 1); break;       /* slanted */
            case 1: x[i] = PDE_R(2.5); y[i] = (pde_real)k; break;                 /* vertical */
            case 2: x[i] = (pde_real)(k % 7); y[i] = (pde_real)(-(k % 7)); break; /* repeats */
            default: x[i] = PDE_R(-1.25); y[i] = PDE_R(8); break;                 /* one point */
            }
        }
        memset(tri, 0x5a, (size_t)cap * 3 * sizeof(int32_t));
        memset(adj, 0x5a, (size_t)cap * 3 * sizeof(int32_t));
        memset(vmap, 0x5a, (size_t)n * sizeof(int32_t));
        pde_mesh_delaunay_info info;
        int rc = pde_mesh_delaunay(x, y, 1, n, tri, adj, cap, vmap, ws, wsz, &info);
        assert_int_equal(rc, PDE_EDEGEN);
        assert_int_equal(info.dim, kind == 3 ? 0 : 1);
        for (size_t i = 0; i < (size_t)cap * 3; i++) {
            if (tri[i] != 0x5a5a5a5a || adj[i] != 0x5a5a5a5a) {
                fail_msg("kind %d: output slot %d written although the call failed", kind, (int)i);
            }
        }
        for (int i = 0; i < n; i++) {
            assert_int_equal(vmap[i], 0x5a5a5a5a);
        }
    }
    /* too few points */
    pde_mesh_delaunay_info info;
    x[0] = 0; y[0] = 0; x[1] = 1; y[1] = 0;
    assert_int_equal(pde_mesh_delaunay(x, y, 1, 1, tri, adj, cap, NULL, ws, wsz, &info), PDE_EDEGEN);
    assert_int_equal(info.dim, 0);
    assert_int_equal(pde_mesh_delaunay(x, y, 1, 2, tri, adj, cap, NULL, ws, wsz, &info), PDE_EDEGEN);
    assert_int_equal(info.dim, 1);
    /* but collinear points plus one off the line are a fan */
    for (int i = 0; i < n - 1; i++) {
        x[i] = (pde_real)i;
        y[i] = (pde_real)(2 * i);
    }
    x[n - 1] = 0;
    y[n - 1] = 1;
    dres r;
    assert_ok(run_delaunay(x, y, 1, n, &r));
    int64_t *cx = lattice_coords(x, n, 1), *cy = lattice_coords(y, n, 1);
    assert_int_equal(check_delaunay(&r, cx, cy, true), n - 2);
    assert_int_equal(r.info.nhull, n);
    dres_free(&r);
    free(cx);
    free(cy);
    free(ws);
    free(vmap);
    free(adj);
    free(tri);
    free(x);
    free(y);
}

static void test_delaunay_merges_duplicates_and_maps_them(void **state)
{
    const int nu = BIG_N / 10;
    /* nu distinct points, each given 1 to 4 times, shuffled */
    int n = 0;
    int *copies = malloc((size_t)nu * sizeof(int));
    rng_seed(5);
    for (int i = 0; i < nu; i++) {
        copies[i] = 1 + rng_int(4);
        n += copies[i];
    }
    pde_real *x = malloc((size_t)n * sizeof(pde_real)), *y = malloc((size_t)n * sizeof(pde_real));
    pde_real *ux = malloc((size_t)nu * sizeof(pde_real)), *uy = malloc((size_t)nu * sizeof(pde_real));
    /* distinct points: a random half of the nodes of a W x W grid */
    int W = (int)ceil(sqrt(2.0 * nu));
    int *perm = malloc((size_t)W * W * sizeof(int));
    for (int i = 0; i < W * W; i++) {
        perm[i] = i;
    }
    for (int i = W * W - 1; i > 0; i--) {
        int j = rng_int(i + 1), t = perm[i];
        perm[i] = perm[j];
        perm[j] = t;
    }
    int k = 0;
    for (int i = 0; i < nu; i++) {
        ux[i] = (pde_real)(perm[i] % W);
        uy[i] = (pde_real)(perm[i] / W);
        for (int c = 0; c < copies[i]; c++, k++) {
            x[k] = ux[i];
            y[k] = uy[i];
        }
    }
    for (int i = n - 1; i > 0; i--) {
        int j = rng_int(i + 1);
        pde_real t = x[i]; x[i] = x[j]; x[j] = t;
        t = y[i]; y[i] = y[j]; y[j] = t;
    }
    dres r, ru;
    assert_ok(run_delaunay(x, y, 1, n, &r));
    int64_t *cx = lattice_coords(x, n, 1), *cy = lattice_coords(y, n, 1);
    check_delaunay(&r, cx, cy, false);
    assert_int_equal(r.info.nverts, nu);
    int ndup = 0;
    for (int i = 0; i < n; i++) {
        ndup += r.vmap[i] != i;
    }
    assert_int_equal(ndup, n - nu);
    /* the same triangle count as the distinct points alone */
    assert_ok(run_delaunay(ux, uy, 1, nu, &ru));
    assert_int_equal(r.info.ntri, ru.info.ntri);
    assert_int_equal(r.info.nhull, ru.info.nhull);
    dres_free(&ru);
    dres_free(&r);
    free(cx);
    free(cy);
    free(ux);
    free(uy);
    free(x);
    free(y);
    free(copies);
    free(perm);
}

static void test_delaunay_merges_points_closer_than_the_snap_grid(void **state)
{
    /* points 1e-12 of the box apart become one vertex; the report says where */
    const int n = 64;
    pde_real x[64], y[64];
    rng_seed(6);
    for (int i = 0; i < n; i += 2) {
        x[i] = (pde_real)(rng_int(1000) + 0.5);
        y[i] = (pde_real)(rng_int(1000) + 0.25);
        x[i + 1] = x[i] + (pde_real)(x[i] * 1e-12);
        y[i + 1] = y[i];
    }
    dres r;
    assert_ok(run_delaunay(x, y, 1, n, &r));
    for (int i = 0; i < n; i += 2) {
        if (r.vmap[i + 1] != r.vmap[i]) {
            fail_msg("points %d and %d (1e-12 apart) not merged: vmap %d, %d", i, i + 1,
                     (int)r.vmap[i], (int)r.vmap[i + 1]);
        }
    }
    /* the snap grid step 2^-e is at most span * 2^-29 */
    assert_true(ldexp(1.0, -r.info.snap_exp) <= 1000.0 * ldexp(1.0, -29));
    dres_free(&r);
}

static void test_delaunay_cocircular_points_are_triangulated(void **state)
{
    /* every integer point of x^2 + y^2 = R^2 (R = 5525 = 5^2 13 17 has 52 of them
     * up to symmetry; 65 = 5 13 on the target, whose test arithmetic is int64)... */
    const int64_t R = BIG_COORD_LIMIT >= 20000 ? 5525 : 65, C = R + 10;
    int cap_pts = 4096, n = 0;
    pde_real *x = malloc((size_t)cap_pts * sizeof(pde_real));
    pde_real *y = malloc((size_t)cap_pts * sizeof(pde_real));
    for (int64_t a = -R; a <= R && n < cap_pts; a++) {
        int64_t b2 = R * R - a * a;
        int64_t b = (int64_t)llround(sqrt((double)b2));
        if (b * b == b2) {
            x[n] = (pde_real)(C + a);
            y[n++] = (pde_real)(C + b);
            if (b != 0) {
                x[n] = (pde_real)(C + a);
                y[n++] = (pde_real)(C - b);
            }
        }
    }
    assert_true(n >= 30);
    int ncirc = n;
    /* ... plus the centre */
    x[n] = (pde_real)C;
    y[n++] = (pde_real)C;
    dres r;
    assert_ok(run_delaunay(x, y, 1, ncirc, &r));
    int64_t *cx = lattice_coords(x, n, 1), *cy = lattice_coords(y, n, 1);
    assert_int_equal(check_delaunay(&r, cx, cy, true), ncirc - 2);
    assert_int_equal(r.info.nhull, ncirc);
    dres_free(&r);
    assert_ok(run_delaunay(x, y, 1, n, &r));
    assert_int_equal(check_delaunay(&r, cx, cy, true), ncirc); /* a wheel */
    dres_free(&r);
    free(cx);
    free(cy);
    free(x);
    free(y);
}

static void test_delaunay_nearly_collinear_real_points_stay_valid(void **state)
{
#if !defined(__SIZEOF_INT128__)
    skip();
#else
    /* y = x / 3 rounded in pde_real: not exactly collinear, snapped exactly */
    const int n = 3000;
    pde_real *x = malloc((size_t)n * sizeof(pde_real)), *y = malloc((size_t)n * sizeof(pde_real));
    rng_seed(7);
    for (int i = 0; i < n; i++) {
        pde_real t = (pde_real)(rng_unit() * 100.0);
        x[i] = t;
        y[i] = t / PDE_R(3);
    }
    x[0] = 50;
    y[0] = 17; /* one point off the line so that something is triangulated */
    dres r;
    int rc = run_delaunay(x, y, 1, n, &r);
    assert_int_equal(rc, 0);
    int64_t *cx = malloc((size_t)n * sizeof(int64_t)), *cy = malloc((size_t)n * sizeof(int64_t));
    snapped(x, y, 1, n, &r.info, cx, cy);
    check_delaunay(&r, cx, cy, true);
    dres_free(&r);
    free(cx);
    free(cy);
    free(x);
    free(y);
#endif
}


static void test_delaunay_snap_follows_the_documented_rule(void **state)
{
    /* {x0, span}: the snap exponent is the largest e with span 2^e <= 2^30 and
     * amax 2^e < 2^62, and the snapped coordinates fill [0, 2^30 + 1] */
    const double boxes[][2] = { { 0, 1 }, { -1e-20, 3e-20 }, { 1e20, 4e19 }, { 1000, 0.5 },
                                { -7, 1e-3 }, { 1e15, 1 } };
    int nbox = PDE_REAL_IS_FLOAT ? 5 : 6; /* 1e15 + [0, 1] collapses in float */
    const int n = 200;
    pde_real x[200], y[200];
    for (int b = 0; b < nbox; b++) {
        rng_seed(20 + (uint64_t)b);
        for (int i = 0; i < n; i++) {
            x[i] = (pde_real)(boxes[b][0] + boxes[b][1] * rng_unit());
            y[i] = (pde_real)(boxes[b][0] + boxes[b][1] * rng_unit());
        }
        pde_mesh_delaunay_info info;
        int cap = pde_mesh_delaunay_capacity(n);
        size_t wsz = pde_mesh_delaunay_workspace_size(n);
        int32_t *tri = malloc((size_t)cap * 12), *adj = malloc((size_t)cap * 12);
        void *ws = malloc(wsz);
        assert_ok(pde_mesh_delaunay(x, y, 1, n, tri, adj, cap, NULL, ws, wsz, &info));
        double lo = INFINITY, hi = -INFINITY, amax = 0;
        int64_t cmax = 0;
        for (int i = 0; i < n; i++) {
            lo = fmin(lo, fmin((double)x[i], (double)y[i]));
            hi = fmax(hi, fmax((double)x[i], (double)y[i]));
            amax = fmax(amax, fmax(fabs((double)x[i]), fabs((double)y[i])));
            int64_t sx = llround(ldexp((double)x[i], info.snap_exp)) - info.snap_ox;
            int64_t sy = llround(ldexp((double)y[i], info.snap_exp)) - info.snap_oy;
            if (sx < 0 || sy < 0 || sx > (1 << 30) + 1 || sy > (1 << 30) + 1) {
                fail_msg("box %d: snapped (%lld, %lld) outside [0, 2^30 + 1]", b, (long long)sx,
                         (long long)sy);
            }
            cmax = sx > cmax ? sx : cmax;
            cmax = sy > cmax ? sy : cmax;
        }
        /* the two axes' spans: the larger one governs (computed as the library does,
         * in pde_real, so the rounding of the difference is the same) */
        pde_real xl = x[0], xh = x[0], yl = y[0], yh = y[0];
        for (int i = 0; i < n; i++) {
            xl = x[i] < xl ? x[i] : xl;
            xh = x[i] > xh ? x[i] : xh;
            yl = y[i] < yl ? y[i] : yl;
            yh = y[i] > yh ? y[i] : yh;
        }
        double span = fmax((double)(pde_real)(xh - xl), (double)(pde_real)(yh - yl));
        int e = info.snap_exp;
        assert_true(ldexp(span, e) <= ldexp(1, 30) && ldexp(amax, e) < ldexp(1, 62));
        if (!(ldexp(span, e + 1) > ldexp(1, 30) || ldexp(amax, e + 1) >= ldexp(1, 62))) {
            fail_msg("box %d: snap exponent %d is not the largest allowed", b, e);
        }
        if (ldexp(amax, e + 1) < ldexp(1, 62) && cmax <= (1 << 29) - 2) {
            fail_msg("box %d: snapped coordinates reach only %lld of 2^30", b, (long long)cmax);
        }
        free(tri);
        free(adj);
        free(ws);
        (void)lo;
        (void)hi;
    }
}

static void test_delaunay_full_range_cocircular_box_corners(void **state)
{
#if !defined(__SIZEOF_INT128__)
    skip();
#else
    /* the corners of the box snap to 0 and 2^30 (the largest triangles the predicates
     * see), plus points on and near their common circle, and the centre */
    const int n = 405;
    pde_real x[405], y[405];
    x[0] = 0; y[0] = 0; x[1] = 1; y[1] = 0; x[2] = 0; y[2] = 1; x[3] = 1; y[3] = 1;
    x[4] = PDE_R(0.5); y[4] = PDE_R(0.5);
    rng_seed(21);
    for (int i = 5; i < n; i++) {
        double a = 6.283185307179586 * rng_unit();
        double r = 0.7071067811865476 * (i % 2 ? 1.0 : 1.0 - 1e-9);
        x[i] = (pde_real)fmin(1.0, fmax(0.0, 0.5 + r * cos(a)));
        y[i] = (pde_real)fmin(1.0, fmax(0.0, 0.5 + r * sin(a)));
    }
    dres r;
    assert_ok(run_delaunay(x, y, 1, n, &r));
    int64_t cx[405], cy[405];
    snapped(x, y, 1, n, &r.info, cx, cy);
    assert_true(cx[1] == (1 << 30) && cy[2] == (1 << 30));
    check_delaunay(&r, cx, cy, true);
    dres_free(&r);
#endif
}

/* ---- Delaunay: interface --------------------------------------------------------------- */

static void test_delaunay_workspace_query_and_max_points_agree(void **state)
{
    int ns[] = { 1, 2, 3, 10, 1000, 123457, PDE_MESH_MAX_POINTS };
    for (size_t i = 0; i < sizeof ns / sizeof ns[0]; i++) {
        size_t b = pde_mesh_delaunay_workspace_size(ns[i]);
        if (b == 0) {
            continue; /* does not fit this target's size_t */
        }
        assert_true(pde_mesh_delaunay_max_points(b) >= ns[i]);
        if (ns[i] < PDE_MESH_MAX_POINTS) {
            assert_true(pde_mesh_delaunay_max_points(b) == ns[i] ||
                        pde_mesh_delaunay_workspace_size(ns[i] + 1) == b);
        }
        assert_true(pde_mesh_delaunay_max_points(b - 1) < ns[i]);
    }
    assert_int_equal(pde_mesh_delaunay_workspace_size(0), 0);
    assert_int_equal(pde_mesh_delaunay_workspace_size(PDE_MESH_MAX_POINTS + 1), 0);
    assert_int_equal(pde_mesh_delaunay_max_points(0), 0);
    /* the stated per-point figure: about 32 bytes per point plus 2 KiB */
    size_t b = pde_mesh_delaunay_workspace_size(100000);
    assert_in_range(b, 3200000, 3200000 + 4096);
    assert_int_equal(pde_mesh_delaunay_capacity(1000), 1998);
}

static void test_delaunay_rejects_bad_arguments_and_small_buffers(void **state)
{
    enum { N = 50 };
    pde_real x[N], y[N];
    for (int i = 0; i < N; i++) {
        x[i] = (pde_real)(i % 7);
        y[i] = (pde_real)(i / 7);
    }
    int cap = pde_mesh_delaunay_capacity(N);
    size_t wsz = pde_mesh_delaunay_workspace_size(N);
    int32_t *tri = malloc((size_t)cap * 12), *adj = malloc((size_t)cap * 12);
    void *ws = malloc(wsz);
    assert_int_equal(pde_mesh_delaunay(x, y, 1, N, tri, adj, cap - 1, NULL, ws, wsz, NULL), PDE_ENOSPC);
    assert_int_equal(pde_mesh_delaunay(x, y, 1, N, tri, adj, cap, NULL, ws, wsz - 1, NULL), PDE_ENOSPC);
    assert_int_equal(pde_mesh_delaunay(x, y, 0, N, tri, adj, cap, NULL, ws, wsz, NULL), PDE_EINVAL);
    assert_int_equal(pde_mesh_delaunay(x, y, 1, 0, tri, adj, cap, NULL, ws, wsz, NULL), PDE_EINVAL);
    assert_int_equal(pde_mesh_delaunay(NULL, y, 1, N, tri, adj, cap, NULL, ws, wsz, NULL), PDE_EINVAL);
    assert_int_equal(pde_mesh_delaunay(x, y, 1, N, NULL, adj, cap, NULL, ws, wsz, NULL), PDE_EINVAL);
    x[17] = (pde_real)NAN;
    assert_int_equal(pde_mesh_delaunay(x, y, 1, N, tri, adj, cap, NULL, ws, wsz, NULL), PDE_EDOM);
    x[17] = (pde_real)INFINITY;
    assert_int_equal(pde_mesh_delaunay(x, y, 1, N, tri, adj, cap, NULL, ws, wsz, NULL), PDE_EDOM);
    x[17] = 3;
    pde_mesh_delaunay_info info;
    assert_ok(pde_mesh_delaunay(x, y, 1, N, tri, adj, cap, NULL, ws, wsz, &info));
    assert_true(info.ntri > 0);
    x[3] = -PDE_REAL_MAX;
    x[4] = PDE_REAL_MAX;
    assert_int_equal(pde_mesh_delaunay(x, y, 1, N, tri, adj, cap, NULL, ws, wsz, NULL), PDE_ERANGE);
    free(ws);
    free(tri);
    free(adj);
}

static void test_delaunay_strided_records_match_separate_arrays(void **state)
{
    const int n = 2000;
    pde_real *xyz = malloc((size_t)n * 3 * sizeof(pde_real));
    pde_real *x = malloc((size_t)n * sizeof(pde_real)), *y = malloc((size_t)n * sizeof(pde_real));
    rng_seed(8);
    for (int i = 0; i < n; i++) {
        x[i] = xyz[3 * i] = (pde_real)rng_unit();
        y[i] = xyz[3 * i + 1] = (pde_real)rng_unit();
        xyz[3 * i + 2] = (pde_real)NAN; /* z is not read */
    }
    dres a, b;
    assert_ok(run_delaunay(x, y, 1, n, &a));
    assert_ok(run_delaunay(xyz, xyz + 1, 3, n, &b));
    assert_int_equal(a.info.ntri, b.info.ntri);
    assert_memory_equal(a.tri, b.tri, (size_t)a.info.ntri * 3 * sizeof(int32_t));
    assert_memory_equal(a.adj, b.adj, (size_t)a.info.ntri * 3 * sizeof(int32_t));
    dres_free(&a);
    dres_free(&b);
    free(xyz);
    free(x);
    free(y);
}

static void test_delaunay_snap_is_exact_on_dyadic_inputs(void **state)
{
    /* multiples of 1/64 in a box of side ~ 100: snap = exact power-of-two scaling */
    const int n = 300;
    pde_real x[300], y[300];
    rng_seed(9);
    for (int i = 0; i < n; i++) {
        x[i] = (pde_real)(rng_int(6400) / 64.0 - 30.0);
        y[i] = (pde_real)(rng_int(6400) / 64.0 + 7.0);
    }
    dres r;
    assert_ok(run_delaunay(x, y, 1, n, &r));
    assert_true(r.info.snap_exp >= 6);
    for (int i = 0; i < n; i++) {
        double sx = ldexp((double)x[i], r.info.snap_exp);
        assert_true(sx == floor(sx)); /* no rounding happened */
    }
    dres_free(&r);
}

/* ---- meshes for the operator tests -------------------------------------------------------- */

typedef struct mesh {
    int n, nt;
    pde_real *x, *y;
    int32_t *tri, *adj, *start, *nbr;
    pde_mesh_graph g;
    int *ring;   /* rings from the hull: 0 on the hull */
} mesh;

static void mesh_from_points(mesh *m, pde_real *x, pde_real *y, int n)
{
    memset(m, 0, sizeof *m);
    m->n = n;
    m->x = x;
    m->y = y;
    int cap = pde_mesh_delaunay_capacity(n);
    size_t wsz = pde_mesh_delaunay_workspace_size(n);
    m->tri = malloc((size_t)cap * 12);
    m->adj = malloc((size_t)cap * 12);
    void *ws = malloc(wsz);
    pde_mesh_delaunay_info info;
    assert_ok(pde_mesh_delaunay(x, y, 1, n, m->tri, m->adj, cap, NULL, ws, wsz, &info));
    free(ws);
    m->nt = info.ntri;
    int gcap = pde_mesh_graph_capacity(m->nt);
    gbuf gs, gn;
    int32_t *start = galloc(&gs, (size_t)(n + 1) * sizeof(int32_t));
    int32_t *nbr = galloc(&gn, (size_t)gcap * sizeof(int32_t));
    assert_ok(pde_mesh_graph_build(m->tri, m->nt, n, start, nbr, gcap, &m->g));
    gcheck(&gs, "graph start");
    gcheck(&gn, "graph nbr");
    /* keep the arrays, drop the guards */
    m->start = malloc((size_t)(n + 1) * sizeof(int32_t));
    m->nbr = malloc((size_t)gcap * sizeof(int32_t));
    memcpy(m->start, start, (size_t)(n + 1) * sizeof(int32_t));
    memcpy(m->nbr, nbr, (size_t)gcap * sizeof(int32_t));
    gfree(&gs);
    gfree(&gn);
    m->g.start = m->start;
    m->g.nbr = m->nbr;
    /* rings from the hull by breadth-first search */
    m->ring = malloc((size_t)n * sizeof(int));
    int *queue = malloc((size_t)n * sizeof(int));
    int head = 0, tail = 0;
    for (int i = 0; i < n; i++) {
        m->ring[i] = -1;
    }
    for (int h = 0; h < 3 * m->nt; h++) {
        if (m->adj[h] < 0) {
            int v = m->tri[h];
            if (m->ring[v] < 0) {
                m->ring[v] = 0;
                queue[tail++] = v;
            }
        }
    }
    while (head < tail) {
        int v = queue[head++];
        for (int k = m->start[v]; k < m->start[v + 1]; k++) {
            int j = m->nbr[k];
            if (m->ring[j] < 0) {
                m->ring[j] = m->ring[v] + 1;
                queue[tail++] = j;
            }
        }
    }
    free(queue);
}

static void mesh_free(mesh *m)
{
    free(m->tri);
    free(m->adj);
    free(m->start);
    free(m->nbr);
    free(m->ring);
    free(m->x);
    free(m->y);
}

/* equilateral lattice of side count mside, spacing h: its Delaunay triangulation is
 * unique and every interior one-ring is a regular hexagon */
static void hex_mesh(mesh *m, int mside, double h)
{
    int n = mside * mside;
    pde_real *x = malloc((size_t)n * sizeof(pde_real)), *y = malloc((size_t)n * sizeof(pde_real));
    for (int j = 0; j < mside; j++) {
        for (int i = 0; i < mside; i++) {
            x[j * mside + i] = (pde_real)((i + 0.5 * (j & 1)) * h);
            y[j * mside + i] = (pde_real)(j * h * 0.8660254037844386);
        }
    }
    mesh_from_points(m, x, y, n);
}

/* n uniform random points of the unit square, seeded */
static void random_square_mesh(mesh *m, int n, uint64_t seed)
{
    pde_real *x = malloc((size_t)n * sizeof(pde_real)), *y = malloc((size_t)n * sizeof(pde_real));
    rng_seed(seed);
    for (int i = 0; i < n; i++) {
        x[i] = (pde_real)rng_unit();
        y[i] = (pde_real)rng_unit();
    }
    mesh_from_points(m, x, y, n);
}

static void test_graph_rings_are_hexagons_on_the_equilateral_lattice(void **state)
{
    mesh m;
    hex_mesh(&m, HEX_M, 1.0);
    int interior = 0;
    for (int i = 0; i < m.n; i++) {
        int deg = m.start[i + 1] - m.start[i];
        if (m.ring[i] >= 2) {  /* ring 1 includes the zig-zag sides' notches */
            if (deg != 6) {
                fail_msg("interior vertex %d has %d neighbours, expected 6", i, deg);
            }
            interior++;
        }
        for (int k = m.start[i] + 1; k < m.start[i + 1]; k++) {
            assert_true(m.nbr[k - 1] < m.nbr[k]); /* ascending, no repeats */
        }
    }
    assert_true(interior >= (HEX_M - 4) * (HEX_M - 4));
    /* every undirected edge in both rows: 2 E = 3 T + h */
    int nhull = 0;
    for (int h = 0; h < 3 * m.nt; h++) {
        nhull += m.adj[h] < 0;
    }
    assert_int_equal(m.start[m.n], 3 * m.nt + nhull);
    mesh_free(&m);
}

static double poly_eval(const double *c, double x, double y)
{
    /* c: 10 coefficients of 1, x, y, x^2, xy, y^2, x^3, x^2 y, x y^2, y^3 */
    return c[0] + c[1] * x + c[2] * y + c[3] * x * x + c[4] * x * y + c[5] * y * y +
           c[6] * x * x * x + c[7] * x * x * y + c[8] * x * y * y + c[9] * y * y * y;
}

static void test_umbrella_is_zero_on_harmonic_quadratics_on_a_regular_interior(void **state)
{
    mesh m;
    hex_mesh(&m, HEX_M, 0.5);
    pde_real *u = malloc((size_t)m.n * sizeof(pde_real)), *lu = malloc((size_t)m.n * sizeof(pde_real));
    /* linear, x^2 - y^2 and xy are harmonic; x^2 + y^2 has umbrella h^2 */
    const double fns[4][10] = { { 0.3, 1.5, -2.0 }, { 0, 0, 0, 1, 0, -1 },
                                { 1, 0, 0, 0, 1, 0 }, { 0, 0, 0, 1, 0, 1 } };
    const double expect[4] = { 0, 0, 0, 0.25 };
    double cx = 0.25 * HEX_M, cy = 0.2 * HEX_M;
    for (int f = 0; f < 4; f++) {
        double umax = 0;
        for (int i = 0; i < m.n; i++) {
            u[i] = (pde_real)poly_eval(fns[f], (double)m.x[i] - cx, (double)m.y[i] - cy);
            umax = fmax(umax, fabs((double)u[i]));
        }
        assert_ok(pde_mesh_laplacian(&m.g, u, lu));
        double worst = 0;
        for (int i = 0; i < m.n; i++) {
            if (m.ring[i] >= 2) {
                worst = fmax(worst, fabs((double)lu[i] - expect[f]));
            }
        }
        /* the coordinates themselves are rounded to pde_real */
        double tol = 64.0 * REAL_EPS * (umax + 1.0);
        if (!(worst <= tol)) {
            fail_msg("function %d: umbrella off by %.3g from %.3g at an interior vertex "
                     "(allowed %.3g)", f, worst, expect[f], tol);
        }
    }
    free(u);
    free(lu);
    mesh_free(&m);
}

static void test_umbrella_on_the_grid_graph_is_the_papers_masks(void **state)
{
    /* the 4-neighbour graph of a W x W grid, built by hand: L is the harmonic mask
     * minus the centre, and 16 L^2 the 13-point biharmonic stencil (20, -8, 2, 1) */
    enum { W = 12 };
    int32_t start[W * W + 1], nbr[4 * W * W];
    int e = 0;
    for (int i = 0; i < W * W; i++) {
        int xx = i % W, yy = i / W;
        start[i] = e;
        if (yy > 0) {
            nbr[e++] = i - W;
        }
        if (xx > 0) {
            nbr[e++] = i - 1;
        }
        if (xx < W - 1) {
            nbr[e++] = i + 1;
        }
        if (yy < W - 1) {
            nbr[e++] = i + W;
        }
    }
    start[W * W] = e;
    pde_mesh_graph g = { W * W, start, nbr };
    pde_real u[W * W], lu[W * W], l2[W * W], t[W * W];
    rng_seed(17);
    for (int i = 0; i < W * W; i++) {
        u[i] = (pde_real)rng_gauss();
    }
    assert_ok(pde_mesh_laplacian(&g, u, lu));
    assert_ok(pde_mesh_bilaplacian(&g, u, l2, t));
#define U(a, b) ((double)u[(b) * W + (a)])
    for (int yy = 2; yy < W - 2; yy++) {
        for (int xx = 2; xx < W - 2; xx++) {
            double n4 = U(xx + 1, yy) + U(xx - 1, yy) + U(xx, yy + 1) + U(xx, yy - 1);
            double d4 = U(xx + 1, yy + 1) + U(xx - 1, yy + 1) + U(xx + 1, yy - 1) + U(xx - 1, yy - 1);
            double f4 = U(xx + 2, yy) + U(xx - 2, yy) + U(xx, yy + 2) + U(xx, yy - 2);
            assert_near(lu[yy * W + xx], n4 / 4 - U(xx, yy), 16 * REAL_EPS * 4);
            double stencil = (20 * U(xx, yy) - 8 * n4 + 2 * d4 + f4) / 16;
            assert_near(l2[yy * W + xx], stencil, 64 * REAL_EPS * 8);
        }
    }
#undef U
}

static void test_bilaplacian_is_zero_on_cubics_two_rings_inside(void **state)
{
    mesh m;
    hex_mesh(&m, HEX_M, 0.5);
    pde_real *u = malloc((size_t)m.n * sizeof(pde_real)), *b = malloc((size_t)m.n * sizeof(pde_real));
    pde_real *t = malloc((size_t)m.n * sizeof(pde_real)), *t2 = malloc((size_t)m.n * sizeof(pde_real));
    double cx = 0.25 * HEX_M, cy = 0.2 * HEX_M;
    rng_seed(12);
    for (int f = 0; f < 11; f++) {
        double c[10] = { 0 };
        if (f < 10) {
            c[f] = 1; /* each monomial, then a random cubic */
        } else {
            for (int k = 0; k < 10; k++) {
                c[k] = rng_unit() - 0.5;
            }
        }
        double umax = 0;
        for (int i = 0; i < m.n; i++) {
            u[i] = (pde_real)poly_eval(c, (double)m.x[i] - cx, (double)m.y[i] - cy);
            umax = fmax(umax, fabs((double)u[i]));
        }
        assert_ok(pde_mesh_bilaplacian(&m.g, u, b, t));
        assert_ok(pde_mesh_laplacian(&m.g, t, t2)); /* L^2 = L applied twice */
        double worst = 0, worst_twice = 0;
        for (int i = 0; i < m.n; i++) {
            worst_twice = fmax(worst_twice, fabs((double)b[i] - (double)t2[i]));
            if (m.ring[i] >= 3) {
                worst = fmax(worst, fabs((double)b[i]));
            }
        }
        assert_true(worst_twice == 0.0);
        double tol = 256.0 * REAL_EPS * (umax + 1.0);
        if (!(worst <= tol)) {
            fail_msg("cubic %d: L^2 u = %.3g two rings inside, expected 0 within %.3g", f,
                     worst, tol);
        }
    }
    free(u);
    free(b);
    free(t);
    free(t2);
    mesh_free(&m);
}

/* ---- smoothing ----------------------------------------------------------------------------- */

static void test_smoothing_step_solves_the_vertex_equation_at_full_weight(void **state)
{
    /* one free vertex: an order-1 step of weight 1 zeroes (L u)_i; an order-2 step of
     * weight 0.5 halves (L^2 u)_i, by the definition of c_i */
    mesh m;
    int n = 400;
    random_square_mesh(&m, n, 13);
    pde_real *u = malloc((size_t)n * sizeof(pde_real)), *a = malloc((size_t)n * sizeof(pde_real));
    pde_real *t = malloc((size_t)n * sizeof(pde_real));
    uint8_t *label = malloc((size_t)n);
    size_t wsz = pde_mesh_smooth_workspace_size(n);
    gbuf gw;
    void *ws = galloc(&gw, wsz);
    int tested = 0;
    for (int v = 0; v < n && tested < 20; v++) {
        if (m.ring[v] < 2) {
            continue;
        }
        tested++;
        for (int i = 0; i < n; i++) {
            u[i] = (pde_real)rng_gauss();
            label[i] = i == v ? PDE_MESH_FREE : PDE_MESH_FIXED;
        }
        assert_ok(pde_mesh_smooth(&m.g, label, u, 1, 1, PDE_R(1), ws, wsz));
        assert_ok(pde_mesh_laplacian(&m.g, u, a));
        assert_near(a[v], 0.0, 256 * REAL_EPS);
        assert_ok(pde_mesh_bilaplacian(&m.g, u, a, t));
        double before = (double)a[v];
        pde_real uv = u[v];
        assert_ok(pde_mesh_smooth(&m.g, label, u, 2, 1, PDE_R(0.5), ws, wsz));
        assert_true(u[v] != uv);
        assert_ok(pde_mesh_bilaplacian(&m.g, u, a, t));
        assert_near(a[v], 0.5 * before, 64 * REAL_EPS * (1 + fabs(before)));
    }
    gcheck(&gw, "smooth workspace");
    gfree(&gw);
    /* weights out of range are refused */
    assert_int_equal(pde_mesh_smooth(&m.g, NULL, u, 2, 1, PDE_R(0.51), ws, wsz), PDE_EINVAL);
    assert_int_equal(pde_mesh_smooth(&m.g, NULL, u, 1, 1, PDE_R(1.01), ws, wsz), PDE_EINVAL);
    assert_int_equal(pde_mesh_smooth(&m.g, NULL, u, 3, 1, PDE_R(0.5), ws, wsz), PDE_EINVAL);
    free(u);
    free(a);
    free(t);
    free(label);
    mesh_free(&m);
}

static void test_smoothing_step_is_the_simultaneous_update(void **state)
{
    /* one step = u + w L u (order 1), u - w (L^2 u) / c (order 2), all from the old u,
     * with c_i = 1 + (1/deg i) sum_j 1/deg j computed here from the graph */
    mesh m;
    int n = 600;
    random_square_mesh(&m, n, 16);
    pde_real *u = malloc((size_t)n * sizeof(pde_real)), *v = malloc((size_t)n * sizeof(pde_real));
    pde_real *a = malloc((size_t)n * sizeof(pde_real)), *t = malloc((size_t)n * sizeof(pde_real));
    uint8_t *label = malloc((size_t)n);
    size_t wsz = pde_mesh_smooth_workspace_size(n);
    void *ws = malloc(wsz);
    for (int order = 1; order <= 2; order++) {
        for (int i = 0; i < n; i++) {
            u[i] = (pde_real)rng_gauss();
            label[i] = rng_int(4) ? PDE_MESH_FREE : PDE_MESH_FIXED;
        }
        memcpy(v, u, (size_t)n * sizeof(pde_real));
        pde_real w = order == 1 ? PDE_R(0.8) : PDE_R(0.4);
        assert_ok(pde_mesh_smooth(&m.g, label, v, order, 1, w, ws, wsz));
        if (order == 1) {
            assert_ok(pde_mesh_laplacian(&m.g, u, a));
        } else {
            assert_ok(pde_mesh_bilaplacian(&m.g, u, a, t));
        }
        for (int i = 0; i < n; i++) {
            double expect = (double)u[i];
            if (label[i] == PDE_MESH_FREE) {
                if (order == 1) {
                    expect += (double)w * (double)a[i];
                } else {
                    int d = m.start[i + 1] - m.start[i];
                    double sum = 0;
                    for (int k = m.start[i]; k < m.start[i + 1]; k++) {
                        sum += 1.0 / (m.start[m.nbr[k] + 1] - m.start[m.nbr[k]]);
                    }
                    expect -= (double)w * (double)a[i] / (1.0 + sum / d);
                }
            }
            if (!(fabs((double)v[i] - expect) <= 64 * REAL_EPS * (1 + fabs(expect)))) {
                fail_msg("order %d, vertex %d (%s): smoothed to %.9g, simultaneous update "
                         "gives %.9g", order, i, label[i] == PDE_MESH_FREE ? "free" : "fixed",
                         (double)v[i], expect);
            }
        }
    }
    free(ws);
    free(u);
    free(v);
    free(a);
    free(t);
    free(label);
    mesh_free(&m);
}

static void test_biharmonic_smoothing_never_grows_its_energy(void **state)
{
    /* with w = 0.5 the step matrix has spectrum in [-1, 1] in the norm
     * sum c_i deg_i u_i^2 on any mesh: the norm never grows, and noise decays */
    mesh m;
    rng_seed(14);
    int n = 1500;
    pde_real *x = malloc((size_t)n * sizeof(pde_real)), *y = malloc((size_t)n * sizeof(pde_real));
    for (int i = 0; i < n; i++) {
        /* clustered, irregular points: degrees vary */
        double r = pow(rng_unit(), 2.0), a = 6.283185307179586 * rng_unit();
        x[i] = (pde_real)(r * cos(a));
        y[i] = (pde_real)(r * sin(a));
    }
    mesh_from_points(&m, x, y, n);
    pde_real *u = malloc((size_t)n * sizeof(pde_real));
    double *wgt = malloc((size_t)n * sizeof(double));
    uint8_t *label = malloc((size_t)n);
    for (int i = 0; i < n; i++) {
        u[i] = (pde_real)rng_gauss();
        label[i] = m.ring[i] >= 1 ? PDE_MESH_FREE : PDE_MESH_FIXED;
        if (label[i] == PDE_MESH_FIXED) {
            u[i] = 0;
        }
        int d = m.start[i + 1] - m.start[i];
        double s = 0;
        for (int k = m.start[i]; k < m.start[i + 1]; k++) {
            s += 1.0 / (m.start[m.nbr[k] + 1] - m.start[m.nbr[k]]);
        }
        wgt[i] = d * (1.0 + s / d);
    }
    size_t wsz = pde_mesh_smooth_workspace_size(n);
    void *ws = malloc(wsz);
    double e_prev = INFINITY, e0 = 0;
    for (int s = 0; s <= 300; s++) {
        double e = 0;
        for (int i = 0; i < n; i++) {
            e += wgt[i] * (double)u[i] * (double)u[i];
        }
        if (s == 0) {
            e0 = e;
        }
        if (e > e_prev * (1 + 1e-5)) {
            fail_msg("step %d: energy grew from %.9g to %.9g", s, e_prev, e);
        }
        e_prev = e;
        assert_ok(pde_mesh_smooth(&m.g, label, u, 2, 1, PDE_R(0.5), ws, wsz));
    }
    print_message("  biharmonic smoothing energy after 300 steps: %.3g of the start\n", e_prev / e0);
    assert_true(e_prev < 0.05 * e0);
    free(ws);
    free(u);
    free(wgt);
    free(label);
    mesh_free(&m);
}

static void test_biharmonic_smoothing_keeps_cubics_with_fixed_rim(void **state)
{
    mesh m;
    hex_mesh(&m, HEX_M, 0.25);
    pde_real *u = malloc((size_t)m.n * sizeof(pde_real)), *u0 = malloc((size_t)m.n * sizeof(pde_real));
    uint8_t *label = malloc((size_t)m.n);
    double c[10] = { 0.1, -0.2, 0.3, 0.05, -0.07, 0.02, 0.01, -0.03, 0.02, 0.015 };
    double cx = 0.125 * HEX_M, cy = 0.1 * HEX_M, umax = 0;
    for (int i = 0; i < m.n; i++) {
        u0[i] = u[i] = (pde_real)poly_eval(c, (double)m.x[i] - cx, (double)m.y[i] - cy);
        label[i] = m.ring[i] >= 3 ? PDE_MESH_FREE : PDE_MESH_FIXED;
        umax = fmax(umax, fabs((double)u[i]));
    }
    size_t wsz = pde_mesh_smooth_workspace_size(m.n);
    void *ws = malloc(wsz);
    assert_ok(pde_mesh_smooth(&m.g, label, u, 2, 50, PDE_R(0.5), ws, wsz));
    double worst = 0;
    for (int i = 0; i < m.n; i++) {
        worst = fmax(worst, fabs((double)u[i] - (double)u0[i]));
    }
    double tol = 2000.0 * REAL_EPS * umax;
    if (!(worst <= tol)) {
        fail_msg("a cubic moved by %.3g under biharmonic smoothing (allowed %.3g)", worst, tol);
    }
    free(ws);
    free(u);
    free(u0);
    free(label);
    mesh_free(&m);
}

/* ---- hole filling --------------------------------------------------------------------------- */

typedef struct fill_case {
    int order;
    double rel_err;
    int iterations;
    int nfree;
} fill_case;

/* fill a disk of radius rad (in lattice steps) in the middle of a hex lattice with
 * values of f, report the largest error relative to max |f| */
static fill_case fill_hex_disk(int order, double rad, double (*f)(double, double), double tol,
                               int max_iter)
{
    mesh m;
    int side = (int)(2.4 * rad) + 14;
    hex_mesh(&m, side, 1.0);
    double cx = 0.5 * (side - 1), cy = 0.4330127 * (side - 1);
    pde_real *u = malloc((size_t)m.n * sizeof(pde_real));
    double *truth = malloc((size_t)m.n * sizeof(double));
    uint8_t *label = malloc((size_t)m.n);
    double fmaxabs = 0;
    int nfree = 0;
    for (int i = 0; i < m.n; i++) {
        double px = (double)m.x[i] - cx, py = (double)m.y[i] - cy;
        truth[i] = f(px / rad, py / rad);
        fmaxabs = fmax(fmaxabs, fabs(truth[i]));
        bool hole = px * px + py * py < rad * rad;
        label[i] = hole ? PDE_MESH_FREE : PDE_MESH_FIXED;
        u[i] = hole ? (pde_real)NAN : (pde_real)truth[i];
        nfree += hole;
        assert_true(!hole || m.ring[i] >= 4);
    }
    size_t wsz = pde_mesh_fill_workspace_size(m.n);
    gbuf gw;
    void *ws = galloc(&gw, wsz);
    pde_mesh_fill_info info;
    int rc = pde_mesh_fill(&m.g, label, u, order, (pde_real)tol, max_iter, ws, wsz, &info);
    gcheck(&gw, "fill workspace");
    gfree(&gw);
    if (rc != 0) {
        fail_msg("pde_mesh_fill returned %d after %d iterations (residual %.3g)", rc,
                 info.iterations, (double)info.residual);
    }
    double worst = 0;
    for (int i = 0; i < m.n; i++) {
        worst = fmax(worst, fabs((double)u[i] - truth[i]));
    }
    fill_case fc = { order, worst / fmaxabs, info.iterations, info.nfree };
    assert_int_equal(info.nfree, nfree);
    free(u);
    free(truth);
    free(label);
    mesh_free(&m);
    return fc;
}

static double f_harm5(double x, double y)
{
    /* Re (x + iy)^5 + Im (x + iy)^3 + x */
    return x * x * x * x * x - 10 * x * x * x * y * y + 5 * x * y * y * y * y +
           (3 * x * x * y - y * y * y) + x;
}

static double f_cubic(double x, double y)
{
    return 0.3 + x - 0.5 * y + 0.7 * x * x - 0.4 * x * y + 0.2 * y * y + x * x * x -
           0.6 * x * x * y + 0.3 * x * y * y - 0.8 * y * y * y;
}

static double f_r2logr(double x, double y)
{
    double dx = x - 2.5, dy = y + 1.5, r2 = dx * dx + dy * dy; /* centre outside the hole */
    return 0.5 * r2 * log(r2);
}

static void test_harmonic_fill_reproduces_harmonic_polynomials(void **state)
{
    double tol = PDE_REAL_IS_FLOAT ? 1e-5 : 1e-10;
    fill_case fc = fill_hex_disk(1, 10.0, f_harm5, tol, 2000);
    print_message("  harmonic fill, %d free (%s): %d iterations, max error %.3g of max |f|\n",
                  fc.nfree, TEST_REAL_NAME, fc.iterations, fc.rel_err);
    double allowed = PDE_REAL_IS_FLOAT ? 2e-4 : 1e-8;
    if (!(fc.rel_err <= allowed)) {
        fail_msg("harmonic degree-5 polynomial reproduced within %.3g, expected %.3g", fc.rel_err,
                 allowed);
    }
}

static void test_biharmonic_fill_reproduces_cubics_and_approximates_r2logr(void **state)
{
    double tol = PDE_REAL_IS_FLOAT ? 1e-5 : 1e-10;
    int maxit = 20000;
    fill_case fc = fill_hex_disk(2, 8.0, f_cubic, tol, maxit);
    print_message("  biharmonic fill of a cubic, %d free (%s): %d iterations, max error %.3g\n",
                  fc.nfree, TEST_REAL_NAME, fc.iterations, fc.rel_err);
    double allowed = PDE_REAL_IS_FLOAT ? 2e-3 : 1e-7;
    if (!(fc.rel_err <= allowed)) {
        fail_msg("cubic reproduced within %.3g, expected %.3g", fc.rel_err, allowed);
    }
    /* r^2 log r is biharmonic but not a polynomial: the error is the umbrella's
     * discretisation error, which halving h cuts by about 15 on this lattice (measured);
     * required: at least 4. In float the solve's rounding (tol 1e-5) dominates. */
    fill_case c1 = fill_hex_disk(2, 4.0, f_r2logr, tol, maxit);
    fill_case c2 = fill_hex_disk(2, 8.0, f_r2logr, tol, maxit);
    print_message("  r^2 log r: max error %.3g (radius 4), %.3g (radius 8)\n", c1.rel_err,
                  c2.rel_err);
    if (PDE_REAL_IS_FLOAT) {
        assert_true(c1.rel_err < 2e-4 && c2.rel_err < 2e-4);
    } else {
        assert_true(c1.rel_err < 1e-6);
        if (!(c2.rel_err < c1.rel_err / 4)) {
            fail_msg("r^2 log r error went from %.3g to %.3g on halving h, expected at least /4",
                     c1.rel_err, c2.rel_err);
        }
    }
}

static void test_fill_solution_satisfies_the_umbrella_equations_on_an_irregular_mesh(void **state)
{
    /* a non-convex free region touching the hull, with a fixed island inside it, on an
     * irregular mesh: at every free vertex (L u) = 0 resp. (L^2 u) = 0 afterwards */
#ifdef TESTKIT_MINI
    const int n = 800;
#else
    const int n = 4000;
#endif
    mesh m;
    pde_real *x = malloc((size_t)n * sizeof(pde_real)), *y = malloc((size_t)n * sizeof(pde_real));
    rng_seed(22);
    for (int i = 0; i < n; i++) {
        double r = sqrt(rng_unit()), a = 6.283185307179586 * rng_unit();
        x[i] = (pde_real)(r * cos(a) * (1 + 0.3 * (i % 3)));
        y[i] = (pde_real)(r * sin(a));
    }
    mesh_from_points(&m, x, y, n);
    pde_real *u = malloc((size_t)n * sizeof(pde_real)), *a1 = malloc((size_t)n * sizeof(pde_real));
    pde_real *t = malloc((size_t)n * sizeof(pde_real));
    uint8_t *label = malloc((size_t)n);
    int nfree = 0;
    double umax = 0;
    for (int i = 0; i < n; i++) {
        double px = (double)m.x[i], py = (double)m.y[i];
        /* a crescent reaching the rim at x > 0, minus a small fixed island */
        bool crescent = px > 0.0 && (px - 0.4) * (px - 0.4) + py * py > 0.1;
        bool island = (px - 0.7) * (px - 0.7) + (py - 0.3) * (py - 0.3) < 0.01;
        label[i] = crescent && !island ? PDE_MESH_FREE : PDE_MESH_FIXED;
        nfree += label[i] == PDE_MESH_FREE;
        u[i] = (pde_real)(sin(3 * px) * cos(2 * py) + px * py);
        umax = fmax(umax, fabs((double)u[i]));
    }
    assert_true(nfree > n / 8);
    size_t wsz = pde_mesh_fill_workspace_size(n);
    void *ws = malloc(wsz);
    double tol = PDE_REAL_IS_FLOAT ? 1e-5 : 1e-11;
    for (int order = 1; order <= 2; order++) {
        pde_real *v = malloc((size_t)n * sizeof(pde_real));
        memcpy(v, u, (size_t)n * sizeof(pde_real));
        pde_mesh_fill_info info;
        int rc = pde_mesh_fill(&m.g, label, v, order, (pde_real)tol, 50000, ws, wsz, &info);
        if (rc != 0) {
            fail_msg("order %d: fill returned %d, residual %.3g after %d iterations", order, rc,
                     (double)info.residual, info.iterations);
        }
        if (order == 1) {
            assert_ok(pde_mesh_laplacian(&m.g, v, a1));
        } else {
            assert_ok(pde_mesh_bilaplacian(&m.g, v, a1, t));
        }
        double worst = 0;
        for (int i = 0; i < n; i++) {
            if (label[i] == PDE_MESH_FREE) {
                worst = fmax(worst, fabs((double)a1[i]));
            } else if (v[i] != u[i]) {
                fail_msg("order %d: fixed vertex %d changed", order, i);
            }
        }
        double allowed = (PDE_REAL_IS_FLOAT ? 1e-3 : 1e-8) * umax;
        print_message("  order %d fill on %d free irregular vertices (%s): %d iterations, "
                      "max |residual| %.3g\n", order, nfree, TEST_REAL_NAME, info.iterations, worst);
        if (!(worst <= allowed)) {
            fail_msg("order %d: the umbrella equation is off by %.3g at a free vertex "
                     "(allowed %.3g)", order, worst, allowed);
        }
        free(v);
    }
    free(ws);
    free(u);
    free(a1);
    free(t);
    free(label);
    mesh_free(&m);
}

static void test_fill_iterations_grow_as_stated(void **state)
{
    /* header: about 3 h (order 1) and 0.45 h^2 (order 2) iterations at 1e-8, h the
     * hole's diameter in vertices; allowed here: about 1.5 times that */
#ifdef TESTKIT_MINI
    double radii[] = { 4, 8 };
#else
    double radii[] = { 4, 8, 16 };
#endif
    for (size_t k = 0; k < sizeof radii / sizeof radii[0]; k++) {
        double h = 2 * radii[k];
        double tol = PDE_REAL_IS_FLOAT ? 1e-5 : 1e-8;
        fill_case a = fill_hex_disk(1, radii[k], f_harm5, tol, 100000);
        fill_case b = fill_hex_disk(2, radii[k], f_cubic, tol, 100000);
        print_message("  hole diameter %g: order 1 %d iterations, order 2 %d iterations\n", h,
                      a.iterations, b.iterations);
        if (a.iterations > 4.5 * h + 10) {
            fail_msg("order 1: %d iterations, stated about 3 h = %.0f", a.iterations, 3 * h);
        }
        if (b.iterations > 0.7 * h * h + 20) {
            fail_msg("order 2: %d iterations, stated about 0.45 h^2 = %.0f", b.iterations,
                     0.45 * h * h);
        }
    }
}

static void test_fill_refuses_free_vertices_without_fixed_neighbours(void **state)
{
    /* two triangles far apart; all of the second one free */
    int32_t tri[6] = { 0, 1, 2, 3, 4, 5 };
    int32_t start[7], nbr[36];
    pde_mesh_graph g;
    assert_ok(pde_mesh_graph_build(tri, 2, 6, start, nbr, 36, &g));
    uint8_t label[6] = { PDE_MESH_FIXED, PDE_MESH_FREE, PDE_MESH_FREE,
                         PDE_MESH_FREE, PDE_MESH_FREE, PDE_MESH_FREE };
    pde_real u[6] = { 1, 2, 3, 4, 5, 6 }, u0[6];
    memcpy(u0, u, sizeof u);
    size_t wsz = pde_mesh_fill_workspace_size(6);
    void *ws = malloc(wsz);
    for (int order = 1; order <= 2; order++) {
        assert_int_equal(pde_mesh_fill(&g, label, u, order, PDE_R(1e-6), 100, ws, wsz, NULL),
                         PDE_ESINGULAR);
        assert_memory_equal(u, u0, sizeof u);
    }
    /* with a fixed vertex in the second triangle it is solvable: both free vertices of a
     * triangle next to fixed ones take the fixed values' harmonic mean */
    label[3] = PDE_MESH_FIXED;
    pde_mesh_fill_info info;
    assert_ok(pde_mesh_fill(&g, label, u, 1, PDE_R(1e-6), 100, ws, wsz, &info));
    assert_near(u[1], 1.0, 1e-5);
    assert_near(u[4], 4.0, 1e-5);
    assert_int_equal(info.nfree, 4);
    /* bad arguments */
    assert_int_equal(pde_mesh_fill(&g, label, u, 3, PDE_R(1e-6), 100, ws, wsz, NULL), PDE_EINVAL);
    assert_int_equal(pde_mesh_fill(&g, label, u, 1, PDE_R(0), 100, ws, wsz, NULL), PDE_EINVAL);
    assert_int_equal(pde_mesh_fill(&g, label, u, 1, PDE_R(1e-6), 100, ws, wsz - 1, NULL), PDE_ENOSPC);
    u[0] = (pde_real)NAN;
    assert_int_equal(pde_mesh_fill(&g, label, u, 1, PDE_R(1e-6), 100, ws, wsz, NULL), PDE_EDOM);
    /* a too small iteration budget says so */
    free(ws);
}

static void test_fill_reports_nonconvergence_within_budget(void **state)
{
    mesh m;
    hex_mesh(&m, 40, 1.0);
    pde_real *u = malloc((size_t)m.n * sizeof(pde_real));
    uint8_t *label = malloc((size_t)m.n);
    for (int i = 0; i < m.n; i++) {
        label[i] = m.ring[i] >= 4 ? PDE_MESH_FREE : PDE_MESH_FIXED;
        u[i] = (pde_real)(m.x[i] * m.y[i]);
    }
    size_t wsz = pde_mesh_fill_workspace_size(m.n);
    void *ws = malloc(wsz);
    pde_mesh_fill_info info;
    assert_int_equal(pde_mesh_fill(&m.g, label, u, 2, PDE_R(1e-12), 5, ws, wsz, &info), PDE_ECONV);
    assert_int_equal(info.iterations, 5);
    assert_true(info.residual > PDE_R(1e-12) && info.residual < PDE_R(1));
    /* below the float build's rounding floor the solve gives up early, saying so; the
     * double build gets there */
    int rc = pde_mesh_fill(&m.g, label, u, 2, PDE_R(1e-10), 100000, ws, wsz, &info);
    print_message("  tol 1e-10 (%s): status %d after %d iterations, residual %.3g\n",
                  TEST_REAL_NAME, rc, info.iterations, (double)info.residual);
    if (PDE_REAL_IS_FLOAT) {
        assert_int_equal(rc, PDE_ECONV);
        assert_true(info.iterations < 5000);
        assert_true(info.residual < PDE_R(1e-4));
    } else {
        assert_int_equal(rc, 0);
        assert_true(info.residual <= PDE_R(1e-10));
    }
    free(ws);
    free(u);
    free(label);
    mesh_free(&m);
}

/* ---- the terrain example --------------------------------------------------------------------- */

static double terrain_f(double x, double y)
{
    return 3.0 * sin(x / 17.0) * cos(y / 23.0) + 0.02 * x + 0.5 * exp(-((x - 60) * (x - 60) + (y - 40) * (y - 40)) / 400.0);
}

static void test_terrain_example_smooths_noise_and_keeps_the_shape(void **state)
{
    /* the umbrella's bias grows with the spacing squared: measured RMS 0.023 at 20000
     * points and 0.063 at 3000 over this 100 x 100 field */
#ifdef TESTKIT_MINI
    const int n = 3000;
    const double bias_max = 0.08;
#else
    const int n = 20000;
    const double bias_max = 0.03;
#endif
    const double sigma = 0.3;
    pde_real *xyz = malloc((size_t)n * 3 * sizeof(pde_real));
    double *truth = malloc((size_t)n * sizeof(double));
    rng_seed(15);
    for (int i = 0; i < n; i++) {
        double x = 100.0 * rng_unit(), y = 100.0 * rng_unit();
        if (i % 50 == 49) {
            x = (double)xyz[3 * (i - 1)]; /* some repeated scan points */
            y = (double)xyz[3 * (i - 1) + 1];
        }
        xyz[3 * i] = (pde_real)x;
        xyz[3 * i + 1] = (pde_real)y;
        truth[i] = terrain_f((double)xyz[3 * i], (double)xyz[3 * i + 1]);
        xyz[3 * i + 2] = (pde_real)(truth[i] + sigma * rng_gauss());
    }
    int cap = pde_mesh_delaunay_capacity(n);
    size_t wsz = pde_mesh_terrain_workspace_size(n);
    gbuf gz, gt, ga, gw;
    pde_real *zo = galloc(&gz, (size_t)n * sizeof(pde_real));
    int32_t *tri = galloc(&gt, (size_t)cap * 12), *adj = galloc(&ga, (size_t)cap * 12);
    void *ws = galloc(&gw, wsz);
    pde_mesh_terrain_params p = { 12, PDE_R(0.5), true };
    pde_mesh_delaunay_info info;
    assert_ok(pde_mesh_terrain(xyz, xyz + 1, xyz + 2, 3, n, &p, zo, tri, adj, cap, &info, ws, wsz));
    {
        /* zero fields are the defaults (12 steps of weight 0.5) */
        pde_mesh_terrain_params p0 = {.fix_hull = true};
        pde_real *z0 = malloc((size_t)n * sizeof(pde_real));
        assert_non_null(z0);
        assert_ok(pde_mesh_terrain(xyz, xyz + 1, xyz + 2, 3, n, &p0, z0, tri, adj, cap, &info, ws, wsz));
        assert_memory_equal(z0, zo, (size_t)n * sizeof(pde_real));
        free(z0);
    }
    gcheck(&gz, "z_out");
    gcheck(&gt, "tri");
    gcheck(&ga, "adj");
    gcheck(&gw, "terrain workspace");
    double e0 = 0, e1 = 0;
    int cnt = 0;
    for (int i = 0; i < n; i++) {
        e0 += pow((double)xyz[3 * i + 2] - truth[i], 2);
        e1 += pow((double)zo[i] - truth[i], 2);
        cnt++;
        if (i % 50 == 49) {
            assert_true(zo[i] == zo[i - 1]); /* duplicates share their vertex */
        }
    }
    e0 = sqrt(e0 / cnt);
    e1 = sqrt(e1 / cnt);
    print_message("  terrain, %d points (%s): RMS error %.3f before, %.3f after %d biharmonic "
                  "steps\n", n, TEST_REAL_NAME, e0, e1, p.steps);
    if (!(e1 < 0.5 * e0)) {
        fail_msg("RMS error %.3f after smoothing, expected below half of %.3f", e1, e0);
    }
    /* the hull is fixed */
    for (int h = 0; h < 3 * info.ntri; h++) {
        if (adj[h] < 0) {
            int v = tri[h];
            assert_true(zo[v] == xyz[3 * v + 2] || v % 50 >= 48); /* unless averaged */
        }
    }
    /* without noise the smoothing changes the terrain little (the umbrella's bias on an
     * irregular mesh) */
    for (int i = 0; i < n; i++) {
        xyz[3 * i + 2] = (pde_real)truth[i];
    }
    assert_ok(pde_mesh_terrain(xyz, xyz + 1, xyz + 2, 3, n, &p, zo, tri, adj, cap, &info, ws, wsz));
    double eb = 0;
    for (int i = 0; i < n; i++) {
        eb += pow((double)zo[i] - truth[i], 2);
    }
    eb = sqrt(eb / n);
    print_message("  terrain without noise: RMS change %.4f\n", eb);
    if (!(eb < bias_max)) {
        fail_msg("a noise-free terrain of amplitude 3 moved by RMS %.4f, expected below %.2f",
                 eb, bias_max);
    }
    /* the smoothing steps are those of pde_mesh_smooth */
    p.weight = PDE_R(0.7);
    assert_int_equal(pde_mesh_terrain(xyz, xyz + 1, xyz + 2, 3, n, &p, zo, tri, adj, cap, &info, ws, wsz),
                     PDE_EINVAL);
    gfree(&gz);
    gfree(&gt);
    gfree(&ga);
    gfree(&gw);
    free(xyz);
    free(truth);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_predicates_are_exact_at_full_range),
        cmocka_unit_test(test_delaunay_random_lattice_points_are_delaunay),
        cmocka_unit_test(test_delaunay_random_real_points_are_delaunay),
        cmocka_unit_test(test_delaunay_small_sets_pass_the_global_empty_circle_test),
        cmocka_unit_test(test_delaunay_regular_grid_gives_right_triangles),
        cmocka_unit_test(test_delaunay_refuses_collinear_and_coincident_points),
        cmocka_unit_test(test_delaunay_merges_duplicates_and_maps_them),
        cmocka_unit_test(test_delaunay_merges_points_closer_than_the_snap_grid),
        cmocka_unit_test(test_delaunay_cocircular_points_are_triangulated),
        cmocka_unit_test(test_delaunay_nearly_collinear_real_points_stay_valid),
        cmocka_unit_test(test_delaunay_snap_follows_the_documented_rule),
        cmocka_unit_test(test_delaunay_full_range_cocircular_box_corners),
        cmocka_unit_test(test_delaunay_workspace_query_and_max_points_agree),
        cmocka_unit_test(test_delaunay_rejects_bad_arguments_and_small_buffers),
        cmocka_unit_test(test_delaunay_strided_records_match_separate_arrays),
        cmocka_unit_test(test_delaunay_snap_is_exact_on_dyadic_inputs),
        cmocka_unit_test(test_graph_rings_are_hexagons_on_the_equilateral_lattice),
        cmocka_unit_test(test_umbrella_is_zero_on_harmonic_quadratics_on_a_regular_interior),
        cmocka_unit_test(test_umbrella_on_the_grid_graph_is_the_papers_masks),
        cmocka_unit_test(test_bilaplacian_is_zero_on_cubics_two_rings_inside),
        cmocka_unit_test(test_smoothing_step_solves_the_vertex_equation_at_full_weight),
        cmocka_unit_test(test_smoothing_step_is_the_simultaneous_update),
        cmocka_unit_test(test_biharmonic_smoothing_never_grows_its_energy),
        cmocka_unit_test(test_biharmonic_smoothing_keeps_cubics_with_fixed_rim),
        cmocka_unit_test(test_harmonic_fill_reproduces_harmonic_polynomials),
        cmocka_unit_test(test_biharmonic_fill_reproduces_cubics_and_approximates_r2logr),
        cmocka_unit_test(test_fill_solution_satisfies_the_umbrella_equations_on_an_irregular_mesh),
        cmocka_unit_test(test_fill_iterations_grow_as_stated),
        cmocka_unit_test(test_fill_refuses_free_vertices_without_fixed_neighbours),
        cmocka_unit_test(test_fill_reports_nonconvergence_within_budget),
        cmocka_unit_test(test_terrain_example_smooths_noise_and_keeps_the_shape),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
