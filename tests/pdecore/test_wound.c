/* pdecore/wound: margin checks, exact coverage, lifting, and the measurements of
 * analytic wounds (cavities in planes and on a cylinder) seen by a pinhole camera. */
#include "testkit.h"
#include <stdlib.h>
#include <string.h>
#include "pdecore/wound.h"

#if defined(PDE_REAL_FLOAT)
#define REL_EXACT 2e-5
#else
#define REL_EXACT 1e-9
#endif

#ifdef TESTKIT_MINI
#define FOCAL 520.0   /* 0.29 mm per pixel at 150 mm */
#define VOL_TOL 0.012
#else
#define FOCAL 1400.0  /* 0.107 mm per pixel at 150 mm, the device's camera */
#define VOL_TOL 0.004
#endif

/* ---- a pinhole camera and analytic scenes --------------------------------------------- */

typedef struct scene scene;
struct scene {
    int w, h;
    double f, cx, cy;
    /* depth Z of lid and bed along the ray (dx, dy, 1); NaN for no hit */
    void (*ray)(const scene *s, double dx, double dy, double *zl, double *zb);
    /* the scene's parameters */
    double z0, A, B, C, R, X0, Y0;
    double n[3], p0[3], rs, hcap;  /* tilted plane with a spherical cap */
};

typedef struct grids {
    pde_real *bed, *lid, *sig;
    int w, h;
} grids;

static void build(const scene *s, grids *g, double sigma)
{
    g->w = s->w;
    g->h = s->h;
    size_t n = (size_t)s->w * (size_t)s->h;
    g->bed = malloc(3 * n * sizeof(pde_real));
    g->lid = malloc(3 * n * sizeof(pde_real));
    g->sig = malloc(n * sizeof(pde_real));
    assert_non_null(g->bed);
    assert_non_null(g->lid);
    assert_non_null(g->sig);
    for (int j = 0; j < s->h; j++) {
        for (int i = 0; i < s->w; i++) {
            double dx = (i - s->cx) / s->f, dy = (j - s->cy) / s->f, zl, zb;
            s->ray(s, dx, dy, &zl, &zb);
            size_t o = (size_t)j * (size_t)s->w + (size_t)i;
            g->lid[3 * o] = (pde_real)(zl * dx);
            g->lid[3 * o + 1] = (pde_real)(zl * dy);
            g->lid[3 * o + 2] = (pde_real)zl;
            g->bed[3 * o] = (pde_real)(zb * dx);
            g->bed[3 * o + 1] = (pde_real)(zb * dy);
            g->bed[3 * o + 2] = (pde_real)zb;
            g->sig[o] = (pde_real)sigma;
        }
    }
}

static void release(grids *g)
{
    free(g->bed);
    free(g->lid);
    free(g->sig);
}

static void project(const scene *s, const double P[3], pde_real *u, pde_real *v)
{
    *u = (pde_real)(s->f * P[0] / P[2] + s->cx);
    *v = (pde_real)(s->f * P[1] / P[2] + s->cy);
}

/* the larger root of a t^2 + b t + c = 0, or NaN */
static double far_root(double a, double b, double c)
{
    double disc = b * b - 4 * a * c;
    if (disc < 0) {
        return NAN;
    }
    return (-b + sqrt(disc)) / (2 * a);
}

/* Scene 1: the plane Z = z0 facing the camera, a half-ellipsoid cavity (semi-axes A
 * along x, B along y, C deep) centred at (X0, Y0, z0). */
static void ray_plane_ellipsoid(const scene *s, double dx, double dy, double *zl, double *zb)
{
    *zl = s->z0;
    double x = s->z0 * dx - s->X0, y = s->z0 * dy - s->Y0;
    *zb = s->z0;
    if ((x / s->A) * (x / s->A) + (y / s->B) * (y / s->B) < 1) {
        double ia = 1 / (s->A * s->A), ib = 1 / (s->B * s->B), ic = 1 / (s->C * s->C);
        double a = dx * dx * ia + dy * dy * ib + ic;
        double b = -2 * (dx * s->X0 * ia + dy * s->Y0 * ib + s->z0 * ic);
        double c = s->X0 * s->X0 * ia + s->Y0 * s->Y0 * ib + s->z0 * s->z0 * ic - 1;
        *zb = far_root(a, b, c);
    }
}

/* Scene 1b: the same plane with a cavity on the left and a raised bump on the right. */
static void ray_plane_pit_and_bump(const scene *s, double dx, double dy, double *zl, double *zb)
{
    *zl = s->z0;
    *zb = s->z0;
    for (int side = -1; side <= 1; side += 2) {
        double X0 = side * s->X0;
        double x = s->z0 * dx - X0, y = s->z0 * dy - s->Y0;
        if ((x / s->A) * (x / s->A) + (y / s->B) * (y / s->B) >= 1) {
            continue;
        }
        double ia = 1 / (s->A * s->A), ib = 1 / (s->B * s->B), ic = 1 / (s->C * s->C);
        double a = dx * dx * ia + dy * dy * ib + ic;
        double b = -2 * (dx * X0 * ia + dy * s->Y0 * ib + s->z0 * ic);
        double c = X0 * X0 * ia + s->Y0 * s->Y0 * ib + s->z0 * s->z0 * ic - 1;
        double disc = b * b - 4 * a * c;
        /* left: the far root (a pit); right: the near root (a bump towards the camera) */
        *zb = side < 0 ? (-b + sqrt(disc)) / (2 * a) : (-b - sqrt(disc)) / (2 * a);
    }
}

/* Scene 2: a tilted plane (unit normal n towards the camera, through p0) with a
 * spherical-cap bowl of sphere radius rs and depth hcap centred at p0. */
static void ray_tilted_bowl(const scene *s, double dx, double dy, double *zl, double *zb)
{
    const double *n = s->n, *p0 = s->p0;
    double t = (n[0] * p0[0] + n[1] * p0[1] + n[2] * p0[2]) / (n[0] * dx + n[1] * dy + n[2]);
    *zl = t;
    *zb = t;
    double e[3] = {t * dx - p0[0], t * dy - p0[1], t - p0[2]};
    double a2 = s->hcap * (2 * s->rs - s->hcap);
    if (e[0] * e[0] + e[1] * e[1] + e[2] * e[2] < a2) {
        double c[3] = {p0[0] + (s->rs - s->hcap) * n[0], p0[1] + (s->rs - s->hcap) * n[1],
                       p0[2] + (s->rs - s->hcap) * n[2]};
        double a = dx * dx + dy * dy + 1;
        double b = -2 * (dx * c[0] + dy * c[1] + c[2]);
        double cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2] - s->rs * s->rs;
        *zb = far_root(a, b, cc);
    }
}

/* Scene 3: a limb, the cylinder of radius R about the axis x = 0, z = z0 + R (parallel
 * to y), with a cavity that is a half-ellipsoid in the limb's own normal coordinates:
 * depth d = C sqrt(1 - (y / A)^2 - (s / B)^2) below the skin along the normal, s the arc
 * length round the limb from its top. Its volume is 2 pi A B C / 3 - pi A B C^2 / (4 R);
 * depth x area gives 2 pi A B C / 3, too much by 3 C / (8 R). */
static double cyl_depth(const scene *s, double th, double y)
{
    double rho = (y / s->A) * (y / s->A) + (s->R * th / s->B) * (s->R * th / s->B);
    return rho < 1 ? s->C * sqrt(1 - rho) : 0;
}

static double cyl_inside(const scene *s, double t, double dx, double dy)
{
    double X = t * dx, Y = t * dy, Zr = s->z0 + s->R - t;
    double r = sqrt(X * X + Zr * Zr), th = atan2(X, Zr);
    return r - (s->R - cyl_depth(s, th, Y)); /* <= 0 in the tissue */
}

static void ray_cylinder(const scene *s, double dx, double dy, double *zl, double *zb)
{
    double zc = s->z0 + s->R;
    double a = dx * dx + 1, b = -2 * zc, c = zc * zc - s->R * s->R;
    double disc = b * b - 4 * a * c;
    if (disc < 0) {
        *zl = *zb = NAN;
        return;
    }
    double t = (-b - sqrt(disc)) / (2 * a);
    *zl = t;
    *zb = t;
    double th = atan2(t * dx, zc - t);
    if (cyl_depth(s, th, t * dy) <= 0) {
        return;
    }
    /* march to the first step inside the tissue (0.05 mm steps skip at most slivers
     * thinner than that at the rim), then bisect */
    double lo = t, hi = t;
    for (int k = 0; k < 800; k++) {
        hi = t + 0.05 * (k + 1);
        if (cyl_inside(s, hi, dx, dy) <= 0) {
            break;
        }
        lo = hi;
    }
    for (int k = 0; k < 48; k++) {
        double mid = 0.5 * (lo + hi);
        if (cyl_inside(s, mid, dx, dy) <= 0) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    *zb = 0.5 * (lo + hi);
}

static void cyl_point(const scene *s, double th, double y, double P[3])
{
    P[0] = s->R * sin(th);
    P[1] = y;
    P[2] = s->z0 + s->R - s->R * cos(th);
}

/* Ramanujan's second approximation of an ellipse's perimeter (relative error ~1e-10
 * for these axis ratios) */
static double ellipse_perimeter(double a, double b)
{
    double h = (a - b) * (a - b) / ((a + b) * (a + b));
    return M_PI * (a + b) * (1 + 3 * h / (10 + sqrt(4 - 3 * h)));
}

static pde_wound_input input_of(const grids *g, const pde_real *poly, int n)
{
    pde_wound_input in;
    memset(&in, 0, sizeof(in));
    in.bed = pde_wound_surface_xyz(g->bed, g->w, g->h);
    in.lid = pde_wound_surface_xyz(g->lid, g->w, g->h);
    in.bed_sigma.data = g->sig;
    in.bed_sigma.width = g->w;
    in.bed_sigma.height = g->h;
    in.bed_sigma.stride = g->w;
    in.margin_xy = poly;
    in.margin_n = n;
    return in;
}

static int measure(const pde_wound_input *in, pde_wound_metrics *m)
{
    size_t sz = pde_wound_workspace_size(in); /* 0: refused, as the measurement says */
    void *work = malloc(sz + 16);
    assert_non_null(work);
    /* a guard past the end: the measurement must stay inside its workspace */
    memset((char *)work + sz, 0xA5, 16);
    int err = pde_wound_measure(in, work, sz, m);
    for (int k = 0; k < 16; k++) {
        if (((unsigned char *)work)[sz + k] != 0xA5) {
            fail_msg("pde_wound_measure wrote past its workspace (%zu bytes)", sz);
        }
    }
    free(work);
    return err;
}

/* 3D polygon area |1/2 sum p_k x p_k+1| */
static double polygon_area3(const double *P, int n)
{
    double a[3] = {0, 0, 0};
    for (int k = 0; k < n; k++) {
        const double *p = P + 3 * k, *q = P + 3 * ((k + 1) % n);
        a[0] += p[1] * q[2] - p[2] * q[1];
        a[1] += p[2] * q[0] - p[0] * q[2];
        a[2] += p[0] * q[1] - p[1] * q[0];
    }
    return 0.5 * sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
}

static scene plane_scene(void)
{
    scene s;
    memset(&s, 0, sizeof(s));
    s.f = FOCAL;
    s.z0 = 150;
    s.A = 10;
    s.B = 7;
    s.C = 5;
    s.X0 = 1.5;
    s.Y0 = -1.0;
    double mmpx = s.z0 / s.f;
    s.w = (int)(2 * (s.A + 3) / mmpx) + 8;
    s.h = (int)(2 * (s.B + 3) / mmpx) + 8;
    s.cx = 0.5 * (s.w - 1) - s.X0 / mmpx;
    s.cy = 0.5 * (s.h - 1) - s.Y0 / mmpx;
    s.ray = ray_plane_ellipsoid;
    return s;
}

/* the ellipse (X0 + A cos, Y0 + B sin) in the plane z0, as an image polygon; the lifted
 * vertices in P when given */
static void plane_margin(const scene *s, int n, pde_real *poly, double *P, int reverse)
{
    for (int k = 0; k < n; k++) {
        double ph = 2 * M_PI * (reverse ? n - k : k) / n;
        double Q[3] = {s->X0 + s->A * cos(ph), s->Y0 + s->B * sin(ph), s->z0};
        project(s, Q, &poly[2 * k], &poly[2 * k + 1]);
        if (P != NULL) {
            /* the image vertex lifted back onto the plane, exactly as stored */
            double dx = ((double)poly[2 * k] - s->cx) / s->f, dy = ((double)poly[2 * k + 1] - s->cy) / s->f;
            P[3 * k] = s->z0 * dx;
            P[3 * k + 1] = s->z0 * dy;
            P[3 * k + 2] = s->z0;
        }
    }
}

/* ---- margin checks ----------------------------------------------------------------------- */

static void test_margin_check_accepts_simple_polygons_in_either_orientation(void **state)
{
    const pde_real sq[] = {10, 10, 30, 10, 30, 20, 10, 20};
    const pde_real sq_cw[] = {10, 10, 10, 20, 30, 20, 30, 10};
    const pde_real conc[] = {10, 10, 40, 10, 40, 40, 25, 20, 10, 40}; /* non-convex */
    const pde_real dup[] = {10, 10, 10, 10, 30, 10, 30, 20, 10, 20, 10, 10};
    assert_int_equal(pde_wound_margin_check(sq, 4, 64, 48, NULL), 0);
    assert_int_equal(pde_wound_margin_check(sq_cw, 4, 64, 48, NULL), 0);
    assert_int_equal(pde_wound_margin_check(conc, 5, 64, 48, NULL), 0);
    assert_int_equal(pde_wound_margin_check(dup, 6, 64, 48, NULL), 0);
    /* touching the interpolable border is allowed */
    const pde_real edge[] = {0, 0, 63, 0, 63, 47, 0, 47};
    assert_int_equal(pde_wound_margin_check(edge, 4, 64, 48, NULL), 0);
}

static void test_margin_check_rejects_bad_polygons_with_their_codes(void **state)
{
    int where = 0;
    const pde_real bowtie[] = {10, 10, 30, 20, 30, 10, 10, 20};
    assert_int_equal(pde_wound_margin_check(bowtie, 4, 64, 48, &where), PDE_EDEGEN);
    assert_in_range(where, 0, 3);
    /* a figure eight touching itself at a vertex */
    const pde_real eight[] = {10, 10, 20, 15, 30, 10, 30, 20, 20, 15, 10, 20};
    assert_int_equal(pde_wound_margin_check(eight, 6, 64, 48, &where), PDE_EDEGEN);
    /* a spike that doubles back on its own edge */
    const pde_real spike[] = {10, 10, 30, 10, 20, 10, 20, 20};
    assert_int_equal(pde_wound_margin_check(spike, 4, 64, 48, &where), PDE_EDEGEN);
    /* a collinear "polygon" has no area */
    const pde_real line[] = {10, 10, 20, 10, 30, 10};
    assert_int_equal(pde_wound_margin_check(line, 3, 64, 48, NULL), PDE_EDEGEN);
    const pde_real out[] = {10, 10, 64, 10, 30, 20};
    assert_int_equal(pde_wound_margin_check(out, 3, 64, 48, &where), PDE_ERANGE);
    assert_int_equal(where, 1);
    const pde_real neg[] = {10, 10, 30, -0.25, 30, 20};
    assert_int_equal(pde_wound_margin_check(neg, 3, 64, 48, &where), PDE_ERANGE);
    pde_real nan_poly[] = {10, 10, 30, 10, 30, 20};
    nan_poly[3] = (pde_real)NAN;
    assert_int_equal(pde_wound_margin_check(nan_poly, 3, 64, 48, &where), PDE_EDOM);
    assert_int_equal(where, 1);
    const pde_real two[] = {10, 10, 30, 10, 30, 10};
    assert_int_equal(pde_wound_margin_check(two, 3, 64, 48, NULL), PDE_EINVAL);
    assert_int_equal(pde_wound_margin_check(two, 2, 64, 48, NULL), PDE_EINVAL);
}

/* ---- exact coverage -------------------------------------------------------------------- */

/* Reference: Sutherland-Hodgman clipping of the (possibly non-convex) polygon by one
 * pixel square; the signed area of the result is exact (degenerate edges cancel). */
static double clip_area(const double *poly, int n, double x0, double y0, double x1, double y1)
{
    double a[2 * 512], b[2 * 512];
    int na = n;
    memcpy(a, poly, sizeof(double) * 2 * (size_t)n);
    for (int side = 0; side < 4; side++) {
        int nb = 0;
        for (int k = 0; k < na; k++) {
            const double *p = a + 2 * k, *q = a + 2 * ((k + 1) % na);
            double dp, dq;
            switch (side) {
            case 0: dp = p[0] - x0; dq = q[0] - x0; break;
            case 1: dp = x1 - p[0]; dq = x1 - q[0]; break;
            case 2: dp = p[1] - y0; dq = q[1] - y0; break;
            default: dp = y1 - p[1]; dq = y1 - q[1]; break;
            }
            if (dp >= 0) {
                b[2 * nb] = p[0];
                b[2 * nb + 1] = p[1];
                nb++;
            }
            if ((dp >= 0) != (dq >= 0)) {
                double t = dp / (dp - dq);
                b[2 * nb] = p[0] + t * (q[0] - p[0]);
                b[2 * nb + 1] = p[1] + t * (q[1] - p[1]);
                nb++;
            }
        }
        na = nb;
        memcpy(a, b, sizeof(double) * 2 * (size_t)nb);
        if (na == 0) {
            return 0;
        }
    }
    double s = 0;
    for (int k = 0; k < na; k++) {
        const double *p = a + 2 * k, *q = a + 2 * ((k + 1) % na);
        s += p[0] * q[1] - p[1] * q[0];
    }
    return 0.5 * s;
}

/* xorshift64* (an LCG's lattice correlates draws a row apart: the Monte Carlo sd of a
 * sum over an image region came out 10-20% low with one) */
static double lcg(uint64_t *s)
{
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return (double)((*s * 2685821657736338717ull) >> 11) / 9007199254740992.0;
}

static double gauss(uint64_t *s)
{
    double u = lcg(s), v = lcg(s);
    if (u < 1e-12) {
        u = 1e-12;
    }
    return sqrt(-2 * log(u)) * cos(2 * M_PI * v);
}

static void test_coverage_is_the_exact_clipped_area_of_every_pixel(void **state)
{
    uint64_t seed = 11;
    enum { W = 40, H = 36 };
    static pde_real cov[W * H];
    size_t wsz = pde_wound_coverage_workspace_size(W);
    void *work = malloc(wsz);
    for (int trial = 0; trial < 12; trial++) {
        /* a random star polygon, non-convex, crossing the window's edges sometimes */
        int n = 5 + (int)(lcg(&seed) * 40);
        double poly[2 * 64];
        pde_real pr[2 * 64];
        double cx = 5 + 30 * lcg(&seed), cy = 5 + 26 * lcg(&seed);
        for (int k = 0; k < n; k++) {
            double ph = 2 * M_PI * (k + 0.3 * lcg(&seed)) / n;
            double r = 3 + 14 * lcg(&seed);
            int kk = (trial & 1) ? n - 1 - k : k; /* both orientations */
            pr[2 * kk] = (pde_real)(cx + r * cos(ph));
            pr[2 * kk + 1] = (pde_real)(cy + r * sin(ph));
        }
        for (int k = 0; k < 2 * n; k++) {
            poly[k] = (double)pr[k];
        }
        double sgn = 0;
        for (int k = 0; k < n; k++) {
            sgn += poly[2 * k] * poly[2 * ((k + 1) % n) + 1] - poly[2 * k + 1] * poly[2 * ((k + 1) % n)];
        }
        pde_view v = {cov, W, H, W};
        assert_ok(pde_wound_coverage(pr, n, 0, 0, &v, work, wsz));
        double worst = 0;
        for (int j = 0; j < H; j++) {
            for (int i = 0; i < W; i++) {
                double ref = clip_area(poly, n, i - 0.5, j - 0.5, i + 0.5, j + 0.5);
                ref = sgn < 0 ? -ref : ref;
                double e = fabs((double)cov[j * W + i] - ref);
                if (e > worst) {
                    worst = e;
                }
            }
        }
        if (!(worst <= (PDE_REAL_IS_FLOAT ? 2e-5 : 1e-12))) {
            fail_msg("trial %d (n = %d): worst pixel coverage error %.3g, expected exact", trial, n, worst);
        }
    }
    /* a pixel-aligned rectangle: whole pixels 1, half pixels 0.5 */
    const pde_real rect[] = {2.5, 3.5, 7.5, 3.5, 7.5, 6, 2.5, 6};
    pde_view v = {cov, W, H, W};
    assert_ok(pde_wound_coverage(rect, 4, 0, 0, &v, work, wsz));
    assert_near(cov[4 * W + 3], 1.0, 1e-6);
    assert_near(cov[6 * W + 5], 0.5, 1e-6);
    assert_near(cov[2 * W + 5], 0.0, 1e-6);
    assert_int_equal(pde_wound_coverage(rect, 4, 0, 0, &v, work, wsz - 8), PDE_ENOSPC);
    free(work);
}

static void test_margin_mask_labels_inside_and_two_rings(void **state)
{
    enum { W = 30, H = 24 };
    uint8_t mask[W * H];
    const pde_real poly[] = {10.5, 8.5, 18.5, 8.5, 18.5, 14.5, 10.5, 14.5};
    int work[W];
    assert_ok(pde_wound_margin_mask(poly, 4, 2, mask, W, H, W, work, sizeof(work)));
    int inside = 0, ring = 0;
    for (int j = 0; j < H; j++) {
        for (int i = 0; i < W; i++) {
            int in = i >= 11 && i <= 18 && j >= 9 && j <= 14;
            int near = !in && i >= 9 && i <= 20 && j >= 7 && j <= 16;
            int want = in ? PDE_WOUND_INSIDE : (near ? PDE_WOUND_RING : PDE_WOUND_OUTSIDE);
            if (mask[j * W + i] != want) {
                fail_msg("pixel (%d, %d): label %d, expected %d", i, j, mask[j * W + i], want);
            }
            inside += mask[j * W + i] == PDE_WOUND_INSIDE;
            ring += mask[j * W + i] == PDE_WOUND_RING;
        }
    }
    assert_int_equal(inside, 8 * 6);
    assert_int_equal(ring, 12 * 10 - 8 * 6);
}

/* ---- lifting ------------------------------------------------------------------------------ */

static void test_lifted_margin_lies_on_the_lid_with_a_point_at_every_crossing(void **state)
{
    scene s = plane_scene();
    grids g;
    build(&s, &g, 0);
    enum { N = 48 };
    pde_real poly[2 * N];
    plane_margin(&s, N, poly, NULL, 0);
    int count = 0;
    assert_ok(pde_wound_margin_lift_count(poly, N, &count));
    /* vertices + crossings of x = k, y = k, x - y = k: bounded by the bounding box */
    assert_true(count > N);
    pde_real *xyz = malloc(sizeof(pde_real) * 3 * (size_t)count);
    pde_real *px = malloc(sizeof(pde_real) * 2 * (size_t)count);
    pde_wound_surface lid = pde_wound_surface_xyz(g.lid, g.w, g.h);
    int got = 0;
    assert_int_equal(pde_wound_margin_lift(&lid, poly, N, xyz, px, count - 1, &got), PDE_ENOSPC);
    assert_int_equal(got, count);
    assert_ok(pde_wound_margin_lift(&lid, poly, N, xyz, px, count, &got));
    assert_int_equal(got, count);
    double per = 0;
    for (int k = 0; k < count; k++) {
        /* on the plane, on the pixel's ray */
        assert_near(xyz[3 * k + 2], s.z0, 1e-9 + 1e-4 * PDE_REAL_IS_FLOAT);
        assert_near(xyz[3 * k], s.z0 * ((double)px[2 * k] - s.cx) / s.f, 1e-6 + 1e-4 * PDE_REAL_IS_FLOAT);
        /* each consecutive pair within one triangle: at most one cell apart */
        int k1 = (k + 1) % count;
        assert_true(fabs((double)px[2 * k1] - (double)px[2 * k]) <= 1.0 + 1e-6);
        assert_true(fabs((double)px[2 * k1 + 1] - (double)px[2 * k + 1]) <= 1.0 + 1e-6);
        double d[3] = {(double)xyz[3 * k1] - (double)xyz[3 * k], (double)xyz[3 * k1 + 1] - (double)xyz[3 * k + 1],
                       (double)xyz[3 * k1 + 2] - (double)xyz[3 * k + 2]};
        per += sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    }
    /* the lifted perimeter of the 48-gon inscribed in the ellipse */
    double ref = 0;
    for (int k = 0; k < N; k++) {
        double a0 = 2 * M_PI * k / N, a1 = 2 * M_PI * (k + 1) / N;
        ref += hypot(s.A * (cos(a1) - cos(a0)), s.B * (sin(a1) - sin(a0)));
    }
    assert_rel(per, ref, 1e-6 + 1e-5 * PDE_REAL_IS_FLOAT, 1.0);
    /* a lid with a hole on the outline */
    size_t o = (size_t)(int)((double)poly[1] + 0.5) * (size_t)g.w + (size_t)(int)((double)poly[0] + 0.5);
    g.lid[3 * o + 2] = (pde_real)NAN;
    assert_int_equal(pde_wound_margin_lift(&lid, poly, N, xyz, px, count, &got), PDE_EEMPTY);
    free(xyz);
    free(px);
    release(&g);
}

/* ---- measurements of analytic wounds ------------------------------------------------------ */

static void test_half_ellipsoid_in_a_plane_gives_its_area_volume_and_extent(void **state)
{
    scene s = plane_scene();
    grids g;
    build(&s, &g, 0.05);
    enum { N = 720 };
    static pde_real poly[2 * N];
    static double P[3 * N];
    for (int rev = 0; rev < 2; rev++) {
        plane_margin(&s, N, poly, P, rev);
        pde_wound_input in = input_of(&g, poly, N);
        pde_wound_metrics m;
        assert_ok(measure(&in, &m));
        double area_poly = polygon_area3(P, N);
        double area = M_PI * s.A * s.B, vol = 2 * M_PI * s.A * s.B * s.C / 3;
        print_message("  plane ellipsoid (%s, %s): area %.4f (polygon %.4f, pi AB %.4f), volume %.3f "
                      "(2 pi ABC / 3 = %.3f, %+.3f%%), max depth %.4f, perimeter %.4f (%.4f), "
                      "L %.4f W %.4f\n", TEST_REAL_NAME, rev ? "cw" : "ccw", (double)m.value.area_mm2, area_poly,
                      area, (double)m.value.volume_mm3, vol, 100 * ((double)m.value.volume_mm3 / vol - 1),
                      (double)m.value.max_depth_mm, (double)m.value.perimeter_mm, ellipse_perimeter(s.A, s.B),
                      (double)m.value.length_mm, (double)m.value.width_mm);
        /* the lid is a plane facing the camera: coverage x facet area is exact */
        assert_rel(m.value.area_mm2, area_poly, REL_EXACT, 1.0);
        assert_rel(m.value.area_mm2, area, 3e-5, 1.0);
        assert_rel(m.value.projected_area_mm2, area_poly, REL_EXACT, 1.0);
        assert_rel(m.value.volume_mm3, vol, VOL_TOL, 1.0);
        assert_near(m.value.raised_volume_mm3, 0.0, 1e-6 * vol);
        assert_near(m.value.max_depth_mm, s.C, 0.02);
        assert_rel(m.value.perimeter_mm, ellipse_perimeter(s.A, s.B), 1e-4, 1.0);
        assert_near(m.value.length_mm, 2 * s.A, 1e-3);
        assert_near(m.value.width_mm, 2 * s.B, 1e-3);
        assert_near(m.value.mean_depth_mm, m.value.volume_mm3 / m.value.area_mm2, 1e-6);
        assert_near(fabs((double)m.plane_normal[2]), 1.0, 1e-6);
        assert_true(m.plane_normal[2] < 0); /* towards the camera */
        assert_near(m.valid_fraction, 1.0, 1e-9);
        /* ruler figures */
        assert_rel(m.value.lxw_mm2, (double)m.value.length_mm * (double)m.value.width_mm, 1e-6, 1.0);
        assert_rel(m.value.ellipse_area_mm2, M_PI / 4 * (double)m.value.length_mm * (double)m.value.width_mm, 1e-6, 1.0);
        assert_rel(m.value.kundin_volume_mm3, 0.327 * (double)m.value.length_mm * (double)m.value.width_mm * (double)m.value.max_depth_mm,
                   1e-6, 1.0);
    }
    release(&g);
}

static void test_tilted_bowl_gives_cap_area_volume_and_bed_area(void **state)
{
    scene s;
    memset(&s, 0, sizeof(s));
    s.f = FOCAL;
    double tilt = 25 * M_PI / 180;
    s.n[0] = sin(tilt);
    s.n[1] = 0.1;
    s.n[2] = -cos(tilt);
    double nn = sqrt(s.n[0] * s.n[0] + s.n[1] * s.n[1] + s.n[2] * s.n[2]);
    for (int k = 0; k < 3; k++) {
        s.n[k] /= nn;
    }
    s.p0[0] = 2;
    s.p0[1] = 1;
    s.p0[2] = 150;
    s.rs = 12;
    s.hcap = 3;
    double a = sqrt(s.hcap * (2 * s.rs - s.hcap));
    double mmpx = 150 / s.f;
    s.w = (int)(2 * (a + 3) / (mmpx * cos(tilt + 0.1))) + 8;
    s.h = (int)(2 * (a + 3) / mmpx) + 8;
    s.cx = 0.5 * (s.w - 1) - s.f * s.p0[0] / s.p0[2];
    s.cy = 0.5 * (s.h - 1) - s.f * s.p0[1] / s.p0[2];
    s.ray = ray_tilted_bowl;
    grids g;
    build(&s, &g, 0.05);
    enum { N = 720 };
    static pde_real poly[2 * N];
    static double P[3 * N];
    /* the rim circle, radius a about p0 in the plane */
    double e1[3] = {s.n[2], 0, -s.n[0]}, e2[3];
    double l1 = sqrt(e1[0] * e1[0] + e1[2] * e1[2]);
    e1[0] /= l1;
    e1[2] /= l1;
    e2[0] = s.n[1] * e1[2] - s.n[2] * e1[1];
    e2[1] = s.n[2] * e1[0] - s.n[0] * e1[2];
    e2[2] = s.n[0] * e1[1] - s.n[1] * e1[0];
    for (int k = 0; k < N; k++) {
        double ph = 2 * M_PI * k / N;
        double Q[3];
        for (int c = 0; c < 3; c++) {
            Q[c] = s.p0[c] + a * (cos(ph) * e1[c] + sin(ph) * e2[c]);
        }
        project(&s, Q, &poly[2 * k], &poly[2 * k + 1]);
        double dx = ((double)poly[2 * k] - s.cx) / s.f, dy = ((double)poly[2 * k + 1] - s.cy) / s.f, zl, zb;
        ray_tilted_bowl(&s, dx, dy, &zl, &zb);
        P[3 * k] = zl * dx;
        P[3 * k + 1] = zl * dy;
        P[3 * k + 2] = zl;
    }
    pde_wound_input in = input_of(&g, poly, N);
    pde_wound_metrics m;
    assert_ok(measure(&in, &m));
    double area = M_PI * a * a, vol = M_PI * s.hcap * s.hcap * (3 * s.rs - s.hcap) / 3;
    double bed = 2 * M_PI * s.rs * s.hcap;
    double area_poly = polygon_area3(P, N);
    print_message("  tilted bowl (%s): area %.4f (polygon %.4f, pi a^2 %.4f), volume %.3f (%.3f, %+.3f%%), "
                  "bed area %.3f (%.3f, %+.3f%%), max depth %.4f\n", TEST_REAL_NAME, (double)m.value.area_mm2,
                  area_poly, area, (double)m.value.volume_mm3, vol, 100 * ((double)m.value.volume_mm3 / vol - 1),
                  (double)m.value.bed_area_mm2, bed, 100 * ((double)m.value.bed_area_mm2 / bed - 1), (double)m.value.max_depth_mm);
    /* a tilted plane: the facets' affine interpolation differs from perspective only in
     * where the outline crosses a facet edge, well below 1e-6 */
    assert_rel(m.value.area_mm2, area_poly, 1e-6 + REL_EXACT, 1.0);
    assert_rel(m.value.area_mm2, area, 3e-5, 1.0);
    assert_rel(m.value.projected_area_mm2, area_poly, 1e-6 + REL_EXACT, 1.0);
    assert_rel(m.value.volume_mm3, vol, VOL_TOL, 1.0);
    assert_rel(m.value.bed_area_mm2, bed, 2 * VOL_TOL, 1.0);
    assert_near(m.value.max_depth_mm, s.hcap, 0.02);
    assert_near(m.value.length_mm, 2 * a, 2e-3);
    assert_near(m.value.width_mm, 2 * a, 2e-3);
    assert_rel(m.value.perimeter_mm, 2 * M_PI * a, 1e-4, 1.0);
    release(&g);
}

static void test_cylinder_cavity_volume_is_exact_where_depth_times_area_overstates(void **state)
{
    scene s;
    memset(&s, 0, sizeof(s));
    s.f = FOCAL;
    s.z0 = 150;
    s.R = 50;
    s.A = 10; /* along the limb */
    s.B = 7;  /* round it */
    s.C = 5;
    double mmpx = s.z0 / s.f;
    s.w = (int)(2 * (s.B + 3) / mmpx) + 8;
    s.h = (int)(2 * (s.A + 3) / mmpx) + 8;
    s.cx = 0.5 * (s.w - 1);
    s.cy = 0.5 * (s.h - 1);
    s.ray = ray_cylinder;
    grids g;
    build(&s, &g, 0.05);
    enum { N = 720 };
    static pde_real poly[2 * N];
    for (int k = 0; k < N; k++) {
        double ph = 2 * M_PI * k / N, Q[3];
        cyl_point(&s, s.B * cos(ph) / s.R, s.A * sin(ph), Q);
        project(&s, Q, &poly[2 * k], &poly[2 * k + 1]);
    }
    pde_wound_input in = input_of(&g, poly, N);
    pde_wound_metrics m;
    assert_ok(measure(&in, &m));
    double v_true = 2 * M_PI * s.A * s.B * s.C / 3 - M_PI * s.A * s.B * s.C * s.C / (4 * s.R);
    double v_dxa = 2 * M_PI * s.A * s.B * s.C / 3; /* depth x area */
    double err = (double)m.value.volume_mm3 / v_true - 1;
    print_message("  cylinder cavity (%s): volume %.3f, true %.3f (%+.3f%%), depth x area %.3f (%+.2f%%, "
                  "3C/8R = %.2f%%); area %.4f (pi AB %.4f), L %.4f (2A %.4f), W %.4f (chord %.4f), "
                  "perimeter %.4f (%.4f), max depth %.4f\n", TEST_REAL_NAME, (double)m.value.volume_mm3, v_true,
                  100 * err, v_dxa, 100 * (v_dxa / v_true - 1), 100 * 3 * s.C / (8 * s.R),
                  (double)m.value.area_mm2, M_PI * s.A * s.B, (double)m.value.length_mm, 2 * s.A, (double)m.value.width_mm,
                  2 * s.R * sin(s.B / s.R), (double)m.value.perimeter_mm, ellipse_perimeter(s.A, s.B),
                  (double)m.value.max_depth_mm);
    assert_rel(m.value.volume_mm3, v_true, VOL_TOL, 1.0);
    /* at least ten times closer to the truth than depth x area */
    assert_true(fabs(err) < 0.1 * (v_dxa / v_true - 1));
    assert_rel(m.value.area_mm2, M_PI * s.A * s.B, 2e-4, 1.0);
    assert_near(m.value.length_mm, 2 * s.A, 2e-3);
    assert_near(m.value.width_mm, 2 * s.R * sin(s.B / s.R), 5e-3);
    assert_rel(m.value.perimeter_mm, ellipse_perimeter(s.A, s.B), 2e-4, 1.0);
    assert_near(m.value.max_depth_mm, s.C, 0.02);
    release(&g);
}

static void test_raised_volume_is_reported_separately_from_the_cavity(void **state)
{
    scene s = plane_scene();
    s.A = 4;
    s.B = 3;
    s.C = 2;
    s.X0 = 5;
    s.Y0 = 0;
    double mmpx = s.z0 / s.f;
    s.w = (int)(2 * 12 / mmpx) + 8;
    s.h = (int)(2 * 7 / mmpx) + 8;
    s.cx = 0.5 * (s.w - 1);
    s.cy = 0.5 * (s.h - 1);
    s.ray = ray_plane_pit_and_bump;
    grids g;
    build(&s, &g, 0.05);
    enum { N = 360 };
    pde_real poly[2 * N];
    for (int k = 0; k < N; k++) {
        double ph = 2 * M_PI * k / N, Q[3] = {10.5 * cos(ph), 5.5 * sin(ph), s.z0};
        project(&s, Q, &poly[2 * k], &poly[2 * k + 1]);
    }
    pde_wound_input in = input_of(&g, poly, N);
    pde_wound_metrics m;
    assert_ok(measure(&in, &m));
    double v = 2 * M_PI * s.A * s.B * s.C / 3;
    print_message("  pit and bump (%s): volume %.4f raised %.4f (each %.4f)\n", TEST_REAL_NAME,
                  (double)m.value.volume_mm3, (double)m.value.raised_volume_mm3, v);
    assert_rel(m.value.volume_mm3, v, 3 * VOL_TOL, 1.0);
    assert_rel(m.value.raised_volume_mm3, v, 3 * VOL_TOL, 1.0);
    assert_near(m.value.max_depth_mm, s.C, 0.03);
    /* the deepest point is in the pit, on the left */
    assert_true((double)m.deepest_xyz[0] < 0);
    release(&g);
}

static void test_volume_sd_matches_the_scatter_of_noisy_beds(void **state)
{
    scene s = plane_scene();
    s.A = 5;
    s.B = 4;
    s.C = 3;
    s.X0 = s.Y0 = 0;
    double mmpx = s.z0 / s.f;
    s.w = (int)(2 * 7 / mmpx) + 8;
    s.h = (int)(2 * 6 / mmpx) + 8;
    s.cx = 0.5 * (s.w - 1);
    s.cy = 0.5 * (s.h - 1);
    double sigma = 0.1;
    grids g;
    build(&s, &g, sigma);
    enum { N = 240 };
    pde_real poly[2 * N];
    plane_margin(&s, N, poly, NULL, 0);
    size_t npx = (size_t)g.w * (size_t)g.h;
    pde_real *clean = malloc(3 * npx * sizeof(pde_real));
    memcpy(clean, g.bed, 3 * npx * sizeof(pde_real));
    pde_wound_input in = input_of(&g, poly, N);
    pde_wound_metrics m0;
    assert_ok(measure(&in, &m0));
    /* the predicted sd: about sigma x pixel area x sqrt(pixels), all at depth ~z0 */
    double apx = mmpx * mmpx;
    double rough = sigma * apx * sqrt((double)m0.coverage_px);
    assert_rel(m0.sd.volume_mm3, rough, 0.1, 1e-9);
    uint64_t seed = 7;
#ifdef TESTKIT_MINI
    enum { TRIALS = 12 };
    const double sd_tol = 0.55;
#else
    enum { TRIALS = 80 };
    const double sd_tol = 0.3;
#endif
    double sum = 0, sum2 = 0;
    for (int t = 0; t < TRIALS; t++) {
        for (size_t o = 0; o < npx; o++) {
            double dz = sigma * gauss(&seed);
            double z = (double)clean[3 * o + 2];
            double k = (z + dz) / z; /* along the pixel's ray */
            for (int c = 0; c < 3; c++) {
                g.bed[3 * o + c] = (pde_real)((double)clean[3 * o + c] * k);
            }
        }
        pde_wound_metrics m;
        assert_ok(measure(&in, &m));
        sum += (double)m.value.volume_mm3;
        sum2 += (double)m.value.volume_mm3 * (double)m.value.volume_mm3;
    }
    double mean = sum / TRIALS, sd = sqrt((sum2 - TRIALS * mean * mean) / (TRIALS - 1));
    print_message("  noisy beds (%s): reported volume sd %.4f mm^3, scatter over %d beds %.4f, "
                  "mean %.3f vs clean %.3f\n", TEST_REAL_NAME, (double)m0.sd.volume_mm3, TRIALS, sd, mean,
                  (double)m0.value.volume_mm3);
    /* a sample sd of n draws has a relative sd of 1 / sqrt(2 (n - 1)): 8% at 80, 21% at
     * 12; the tolerance is about 3.5 of those (400 draws gave 0.977 of the reported sd) */
    assert_rel(sd, m0.sd.volume_mm3, sd_tol, 1e-9);
    assert_near(mean, m0.value.volume_mm3, 4 * (double)m0.sd.volume_mm3 / sqrt(TRIALS));
    free(clean);
    /* the margin's position: area_sd = perimeter x margin sd, and an outward offset of
     * the outline by that much changes the area by about as much */
    memcpy(g.bed, g.lid, 3 * npx * sizeof(pde_real));
    in.margin_sd_mm = (pde_real)0.2;
    pde_wound_metrics m1, m2;
    assert_ok(measure(&in, &m1));
    assert_rel(m1.sd.area_mm2, 0.2 * (double)m1.value.perimeter_mm, 1e-6, 1.0);
    pde_real grown[2 * N];
    for (int k = 0; k < N; k++) {
        double ph = 2 * M_PI * k / N;
        double Q[3] = {(s.A + 0.2) * cos(ph), (s.B + 0.2) * sin(ph), s.z0};
        project(&s, Q, &grown[2 * k], &grown[2 * k + 1]);
    }
    in.margin_xy = grown;
    assert_ok(measure(&in, &m2));
    assert_rel((double)m2.value.area_mm2 - (double)m1.value.area_mm2, m1.sd.area_mm2, 0.05, 1e-9);
    /* errors correlated over 2 mm of margin only: the margin terms scale by
     * sqrt(2 mm / perimeter), length and width get sqrt(2) x 0.2 mm */
    in.margin_xy = poly;
    in.margin_corr_mm = (pde_real)2.0;
    pde_wound_metrics m3;
    assert_ok(measure(&in, &m3));
    double fc = sqrt(2.0 / (double)m3.value.perimeter_mm);
    assert_rel(m3.sd.area_mm2, fc * (double)m1.sd.area_mm2, 1e-5, 1e-9);
    assert_rel(m3.sd.perimeter_mm, fc * 2 * M_PI * 0.2, 1e-5, 1e-9);
    assert_rel(m3.sd.length_mm, sqrt(2.0) * 0.2, 1e-5, 1e-9);
    in.margin_corr_mm = (pde_real)1e6; /* longer than the margin: a uniform offset */
    assert_ok(measure(&in, &m3));
    assert_rel(m3.sd.area_mm2, m1.sd.area_mm2, 1e-6, 1e-9);
    assert_rel(m3.sd.length_mm, 0.4, 1e-6, 1e-9);
    release(&g);
}

/* The averaged max depth (max_depth_smooth_px): on a clean bed it is the depth, lowered
 * by well under 0.05 mm on a rounded bottom; on noisy beds the single deepest pixel is
 * biased up by the largest noise sample while the average is not, and the averaged
 * depth's sd is that of the average (much smaller), which its scatter follows. */
static void test_averaged_max_depth_is_robust_and_its_sd_is_the_averages(void **state)
{
    (void)state;
    scene s = plane_scene();
    grids g;
    const double sigma = 0.1;
    build(&s, &g, sigma);
    enum { N = 240 };
    pde_real poly[2 * N];
    plane_margin(&s, N, poly, NULL, 0);
    size_t npx = (size_t)g.w * (size_t)g.h;
    pde_real *clean = malloc(3 * npx * sizeof(pde_real));
    memcpy(clean, g.bed, 3 * npx * sizeof(pde_real));
    pde_wound_input in = input_of(&g, poly, N);
    pde_wound_metrics one, avg;
    assert_ok(measure(&in, &one));
    in.max_depth_smooth_px = 4;
    assert_ok(measure(&in, &avg));
    assert_near(one.value.max_depth_mm, s.C, 0.02);
    assert_true(avg.value.max_depth_mm <= one.value.max_depth_mm + 1e-9);
    /* the average lowers a rounded bottom by about the window's variance (2 x 80/12 px^2
     * each way) times the curvatures (C / A^2, C / B^2) / 2: 0.01 mm at the device's
     * 0.107 mm a pixel, 0.09 mm at 0.29 */
    double mmpx = s.z0 / s.f, kv = 2 * 80.0 / 12.0 * mmpx * mmpx;
    double lower = 0.5 * kv * (s.C / (s.A * s.A) + s.C / (s.B * s.B));
    assert_near(avg.value.max_depth_mm, s.C - lower, 0.3 * lower + 0.005);
    /* the ruler's Kundin volume follows the max depth the measurement reports */
    assert_rel(avg.value.kundin_volume_mm3, 0.327 * (double)avg.value.length_mm *
               (double)avg.value.width_mm * (double)avg.value.max_depth_mm, 1e-6, 1.0);
    /* the noise term: sigma times the root of the window's squared weights (two
     * triangles of 17 taps: 0.0745 each way), against sigma for a single pixel */
    assert_rel(avg.sd.max_depth_mm, sigma * 0.0745, 0.1, 1e-9);
    assert_true(one.sd.max_depth_mm > 0.9 * sigma);
    in.max_depth_smooth_px = 17;
    pde_wound_metrics bad;
    assert_int_equal(measure(&in, &bad), PDE_EINVAL);
    uint64_t seed = 11;
#ifdef TESTKIT_MINI
    enum { TRIALS = 6 };
#else
    enum { TRIALS = 30 };
#endif
    double s1 = 0, sa = 0, sa2 = 0;
    for (int t = 0; t < TRIALS; t++) {
        for (size_t o = 0; o < npx; o++) {
            double z = (double)clean[3 * o + 2];
            double k = (z + sigma * gauss(&seed)) / z;
            for (int c = 0; c < 3; c++) {
                g.bed[3 * o + c] = (pde_real)((double)clean[3 * o + c] * k);
            }
        }
        pde_wound_metrics m;
        in.max_depth_smooth_px = 0;
        assert_ok(measure(&in, &m));
        s1 += (double)m.value.max_depth_mm;
        in.max_depth_smooth_px = 4;
        assert_ok(measure(&in, &m));
        sa += (double)m.value.max_depth_mm;
        sa2 += (double)m.value.max_depth_mm * (double)m.value.max_depth_mm;
    }
    double b1 = s1 / TRIALS - s.C, ma = sa / TRIALS;
    double sda = sqrt(fmax(sa2 / TRIALS - ma * ma, 0) * TRIALS / (TRIALS - 1));
    print_message("  max depth over %d noisy beds (%s): single pixel %+.3f mm off, averaged %+.3f mm "
                  "off (%.3f expected of the average), its scatter %.4f mm against a reported sd of "
                  "%.4f\n", TRIALS, TEST_REAL_NAME, b1, ma - s.C, -lower, sda,
                  (double)avg.sd.max_depth_mm);
    assert_true(b1 > 0.2);                       /* the largest noise sample */
    assert_near(ma, s.C - lower, 0.3 * lower + 0.01); /* the average is not fooled */
    assert_true(sda < 3.0 * (double)avg.sd.max_depth_mm && sda > 0.2 * (double)avg.sd.max_depth_mm);
    free(clean);
    release(&g);
}

static void test_measure_refuses_inputs_it_cannot_measure(void **state)
{
    scene s = plane_scene();
    grids g;
    build(&s, &g, 0.05);
    enum { N = 64 };
    pde_real poly[2 * N];
    plane_margin(&s, N, poly, NULL, 0);
    pde_wound_input in = input_of(&g, poly, N);
    pde_wound_metrics m;
    size_t sz = pde_wound_workspace_size(&in);
    assert_true(sz > 0);
    void *work = malloc(sz);
    assert_int_equal(pde_wound_measure(&in, work, sz - 1, &m), PDE_ENOSPC);
    /* a self-intersecting outline */
    pde_real bow[2 * N];
    memcpy(bow, poly, sizeof(bow));
    pde_real t0 = bow[10], t1 = bow[11];
    bow[10] = bow[40];
    bow[11] = bow[41];
    bow[40] = t0;
    bow[41] = t1;
    in.margin_xy = bow;
    assert_int_equal(pde_wound_measure(&in, work, sz, &m), PDE_EDEGEN);
    /* an outline leaving the image */
    pde_real out[2 * N];
    memcpy(out, poly, sizeof(out));
    out[0] = (pde_real)(g.w - 0.75);
    in.margin_xy = out;
    assert_int_equal(pde_wound_measure(&in, work, sz, &m), PDE_ERANGE);
    in.margin_xy = poly;
    /* a bed with no valid pixel inside the margin */
    size_t npx = (size_t)g.w * (size_t)g.h;
    pde_real *save = malloc(3 * npx * sizeof(pde_real));
    memcpy(save, g.bed, 3 * npx * sizeof(pde_real));
    for (size_t o = 0; o < npx; o++) {
        g.bed[3 * o + 2] = (pde_real)NAN;
    }
    assert_int_equal(pde_wound_measure(&in, work, sz, &m), PDE_EEMPTY);
    memcpy(g.bed, save, 3 * npx * sizeof(pde_real));
    /* a hole in a quarter of the bed: filled by mean depth, counted in the sd */
    pde_wound_metrics full, holed;
    assert_ok(pde_wound_measure(&in, work, sz, &full));
    int hx0 = g.w / 2, hy0 = g.h / 2;
    for (int j = hy0; j < hy0 + g.h / 8; j++) {
        for (int i = hx0; i < hx0 + g.w / 8; i++) {
            g.bed[3 * ((size_t)j * (size_t)g.w + (size_t)i) + 2] = (pde_real)NAN;
        }
    }
    assert_ok(pde_wound_measure(&in, work, sz, &holed));
    assert_true(holed.valid_fraction < 0.99 && holed.valid_fraction > 0.8);
    assert_true(fabs((double)holed.value.volume_mm3 - (double)full.value.volume_mm3) < 2 * (double)holed.sd.volume_mm3);
    assert_true(holed.sd.volume_mm3 > full.sd.volume_mm3);
    in.min_valid_fraction = (pde_real)0.99;
    assert_int_equal(pde_wound_measure(&in, work, sz, &m), PDE_EEMPTY);
    in.min_valid_fraction = 0;
    memcpy(g.bed, save, 3 * npx * sizeof(pde_real));
    /* a lid that does not reach the margin */
    size_t o = (size_t)(int)((double)poly[1]) * (size_t)g.w + (size_t)(int)((double)poly[0]);
    g.lid[3 * o + 2] = (pde_real)NAN;
    assert_int_equal(pde_wound_measure(&in, work, sz, &m), PDE_EEMPTY);
    free(save);
    free(work);
    release(&g);
}

/* ---- automatic margin ------------------------------------------------------------------ */

typedef struct auto_scene {
    scene s;
    grids g;
    pde_real *white;
} auto_scene;

/* a small cavity (semi-axes A x B mm, depth C) in a plane, 12 mm of skin round it; bed noise
 * sigma; a white frame with Lambertian shading, a textured skin albedo and a darker bed */
static void auto_build(auto_scene *a, double A, double B, double C, double sigma, int with_white,
                       uint64_t seed)
{
    scene *s = &a->s;
    memset(s, 0, sizeof(*s));
    s->f = FOCAL;
    s->z0 = 150;
    s->A = A;
    s->B = B;
    s->C = C;
    s->X0 = 0.5;
    s->Y0 = -0.3;
    double mmpx = s->z0 / s->f;
    s->w = (int)(2 * 13 / mmpx);
    s->h = (int)(2 * 11 / mmpx);
    s->cx = 0.5 * (s->w - 1);
    s->cy = 0.5 * (s->h - 1);
    s->ray = ray_plane_ellipsoid;
    build(s, &a->g, sigma);
    size_t npx = (size_t)s->w * (size_t)s->h;
    a->white = with_white ? malloc(npx * sizeof(pde_real)) : NULL;
    for (size_t o = 0; o < npx; o++) {
        double z = (double)a->g.bed[3 * o + 2], k = (z + sigma * gauss(&seed)) / z;
        double X = (double)a->g.bed[3 * o], Y = (double)a->g.bed[3 * o + 1];
        if (a->white != NULL) {
            double x = X - s->X0, y = Y - s->Y0;
            int in = (x / s->A) * (x / s->A) + (y / s->B) * (y / s->B) < 1;
            double alb = in ? 0.45 : 0.8 * (1 + 0.04 * gauss(&seed));
            double r2 = X * X + Y * Y + z * z;
            a->white[o] = (pde_real)(900 * alb * z / sqrt(r2) * (150 * 150) / r2);
        }
        for (int c = 0; c < 3; c++) {
            a->g.bed[3 * o + c] = (pde_real)((double)a->g.bed[3 * o + c] * k);
        }
    }
}

static void auto_release(auto_scene *a)
{
    free(a->white);
    release(&a->g);
}

static int auto_run(auto_scene *a, pde_real ax, pde_real ay, int half, pde_real *xy, int cap,
                    int *n, pde_wound_auto_info *info)
{
    pde_wound_auto_params p;
    memset(&p, 0, sizeof(p));
    p.aim_x = ax;
    p.aim_y = ay;
    p.window_half_px = half;
    size_t sz = pde_wound_auto_workspace_size(&p);
    assert_true(sz > 0);
    void *work = malloc(sz);
    pde_wound_surface surf = pde_wound_surface_xyz(a->g.bed, a->g.w, a->g.h);
    pde_cview white = {a->white, a->g.w, a->g.h, a->g.w};
    int err = pde_wound_auto_margin(&surf, a->white ? &white : NULL, &p, xy, cap, n, info, work, sz);
    free(work);
    return err;
}

/* the wound's true centre in the image */
static void auto_aim(const auto_scene *a, pde_real *ax, pde_real *ay)
{
    double Q[3] = {a->s.X0, a->s.Y0, a->s.z0};
    project(&a->s, Q, ax, ay);
}

static double auto_area(auto_scene *a, const pde_real *xy, int n)
{
    pde_wound_input in = input_of(&a->g, xy, n);
    pde_wound_metrics m;
    assert_ok(measure(&in, &m));
    return (double)m.value.area_mm2;
}

#define AUTO_CAP 4096
#define AUTO_HALF ((int)(11.5 * FOCAL / 150.0))

/* proposes a margin aimed dx_mm right of the wound's centre; checks that it is a valid
 * outline and returns the lid area it encloses */
static double auto_found(auto_scene *a, double dx_mm, pde_real *xy, int *n, pde_wound_auto_info *info)
{
    pde_real ax, ay;
    auto_aim(a, &ax, &ay);
    ax += (pde_real)(dx_mm * a->s.f / a->s.z0);
    assert_ok(auto_run(a, ax, ay, AUTO_HALF, xy, AUTO_CAP, n, info));
    assert_int_equal(info->reason, PDE_WOUND_AUTO_OK);
    assert_int_equal(pde_wound_margin_check(xy, *n, a->g.w, a->g.h, NULL), 0);
    return auto_area(a, xy, *n);
}

static void test_auto_margin_finds_a_cavity_below_the_skin(void **state)
{
    auto_scene a;
    auto_build(&a, 6, 4.5, 3.0, 0.05, 0, 5);
    static pde_real xy[2 * AUTO_CAP];
    int n = 0;
    pde_wound_auto_info info;
    /* a clinician aims roughly: 1 mm off centre */
    double area = auto_found(&a, 1.0, xy, &n, &info), truth = M_PI * a.s.A * a.s.B;
    print_message("  auto margin, cavity 3 mm (%s): %d vertices, area %.3f vs %.3f (%+.2f%%), skin scale "
                  "%.3f mm, detection %.2f mm, trace %.2f mm, %d samples\n", TEST_REAL_NAME, n, area, truth,
                  100 * (area / truth - 1), (double)info.skin_scale_mm, (double)info.depth_threshold_mm,
                  (double)info.trace_depth_mm, info.skin_samples);
    assert_rel(area, truth, 0.02, 1.0);
    /* the skin scale is the bed noise's */
    assert_rel(info.skin_scale_mm, 0.05, 0.3, 1e-9);
    auto_release(&a);
}

static void test_auto_margin_finds_a_shallow_wound_by_its_reflectance(void **state)
{
    auto_scene a;
    auto_build(&a, 6, 4.5, 0.2, 0.02, 1, 9);
    static pde_real xy[2 * AUTO_CAP];
    int n = 0;
    pde_wound_auto_info info;
    double area = auto_found(&a, 0.0, xy, &n, &info), truth = M_PI * a.s.A * a.s.B;
    print_message("  auto margin, 0.2 mm deep, by reflectance (%s): %d vertices, area %.3f vs %.3f (%+.2f%%), "
                  "reflectance scale %.3f, threshold %.2f\n", TEST_REAL_NAME, n, area, truth,
                  100 * (area / truth - 1), (double)info.reflectance_scale, (double)info.reflectance_threshold);
    assert_rel(area, truth, 0.02, 1.0);
    /* without the white frame the same wound is too shallow to find */
    pde_real ax, ay;
    auto_aim(&a, &ax, &ay);
    free(a.white);
    a.white = NULL;
    assert_int_equal(auto_run(&a, ax, ay, AUTO_HALF, xy, AUTO_CAP, &n, &info), PDE_EDEGEN);
    assert_int_equal(info.reason, PDE_WOUND_AUTO_NO_REGION);
    auto_release(&a);
}

static void test_auto_margin_says_why_it_found_nothing(void **state)
{
    auto_scene a;
    auto_build(&a, 6, 4.5, 3.0, 0.05, 0, 13);
    static pde_real xy[2 * AUTO_CAP];
    int n = 0;
    pde_wound_auto_info info;
    pde_real ax, ay;
    auto_aim(&a, &ax, &ay);
    /* aimed at healthy skin, 9 mm to the side */
    pde_real sx = ax + (pde_real)(9.0 * a.s.f / a.s.z0);
    assert_int_equal(auto_run(&a, sx, ay, AUTO_HALF / 3, xy, AUTO_CAP, &n, &info), PDE_EDEGEN);
    assert_int_equal(info.reason, PDE_WOUND_AUTO_NO_REGION);
    /* too small an output */
    assert_int_equal(auto_run(&a, ax, ay, AUTO_HALF, xy, 16, &n, &info), PDE_ENOSPC);
    assert_int_equal(info.reason, PDE_WOUND_AUTO_TOO_MANY);
    assert_true(n > 16);
    /* outside the image */
    assert_int_equal(auto_run(&a, -3, ay, AUTO_HALF, xy, AUTO_CAP, &n, &info), PDE_ERANGE);
    assert_int_equal(info.reason, PDE_WOUND_AUTO_OUTSIDE);
    /* aimed where there is no surface (the bed's left third is background) */
    for (int j = 0; j < a.g.h; j++) {
        for (int i = 0; i < a.g.w / 3; i++) {
            a.g.bed[3 * ((size_t)j * (size_t)a.g.w + (size_t)i) + 2] = (pde_real)NAN;
        }
    }
    assert_int_equal(auto_run(&a, (pde_real)(a.g.w / 6), ay, AUTO_HALF / 3, xy, AUTO_CAP, &n, &info),
                     PDE_EEMPTY);
    assert_int_equal(info.reason, PDE_WOUND_AUTO_NOT_ON_SKIN);
    assert_string_equal(pde_wound_auto_reason_str(info.reason), "aim point is not on skin");
    auto_release(&a);
    /* a groove that runs out of the window is no closed region */
    auto_build(&a, 100, 2.0, 2.0, 0.05, 0, 17);
    auto_aim(&a, &ax, &ay);
    assert_int_equal(auto_run(&a, ax, ay, AUTO_HALF, xy, AUTO_CAP, &n, &info), PDE_ERANGE);
    assert_int_equal(info.reason, PDE_WOUND_AUTO_OPEN);
    auto_release(&a);
}

static void test_ruler_figures_follow_their_definitions(void **state)
{
    pde_real r[3];
    pde_wound_ruler(PDE_R(40), PDE_R(25), PDE_R(6), r);
    assert_near(r[0], 1000.0, 1e-4);
    assert_near(r[1], M_PI * 250.0, 1e-3);
    assert_near(r[2], 0.327 * 6000.0, 1e-3);
}

/* ---- the trace against a detected edge ---------------------------------------------------- */

/* a plane facing the camera at z mm: every pixel step is z / f mm */
static pde_real *facing_plane(int w, int h, double f, double z)
{
    pde_real *p = malloc(3 * (size_t)w * (size_t)h * sizeof *p);
    assert_non_null(p);
    for (int j = 0; j < h; j++) {
        for (int i = 0; i < w; i++) {
            size_t k = 3 * ((size_t)j * (size_t)w + (size_t)i);
            p[k] = (pde_real)((i - 0.5 * w) * z / f);
            p[k + 1] = (pde_real)((j - 0.5 * h) * z / f);
            p[k + 2] = (pde_real)z;
        }
    }
    return p;
}

static void circle_px(pde_real *xy, int n, double cx, double cy, double r)
{
    for (int k = 0; k < n; k++) {
        double a = 2.0 * 3.14159265358979323846 * k / n;
        xy[2 * k] = (pde_real)(cx + r * cos(a));
        xy[2 * k + 1] = (pde_real)(cy + r * sin(a));
    }
}

static void test_trace_offsets_measure_the_distance_to_the_edge_in_mm(void **state)
{
    (void)state;
    enum { W = 64, H = 64, NT = 60, NE = 400 };
    const double f = 500.0, z = 150.0, mmpx = z / f; /* 0.3 mm per pixel */
    pde_real *xyz = facing_plane(W, H, f, z);
    pde_wound_surface s = pde_wound_surface_xyz(xyz, W, H);
    static pde_real trace[2 * NT], edge[2 * NE], pulled[2 * NT], off[NT];
    circle_px(edge, NE, 32, 32, 20);
    /* a trace 5 px outside the edge (on skin): +1.5 mm everywhere */
    circle_px(trace, NT, 32, 32, 25);
    pde_wound_trace_info ti;
    assert_int_equal(pde_wound_trace_offsets(&s, trace, NT, edge, NE, PDE_R(0.3), off, pulled, &ti), 0);
    double chord = 20.0 * (1 - cos(3.14159265358979323846 / NE)) * mmpx; /* the edge polygon's sag */
    assert_near(ti.mm_per_px, mmpx, 1e-4);
    assert_near(ti.mean_mm, 5 * mmpx, chord + 1e-4);
    assert_near(ti.rms_mm, 5 * mmpx, chord + 1e-4);
    assert_near(ti.max_mm, 5 * mmpx, chord + 1e-4);
    assert_near(ti.off_fraction, 1.0, 1e-6);
    assert_int_equal(ti.moved, NT);
    for (int k = 0; k < NT; k++) {
        assert_near(off[k], 5 * mmpx, chord + 1e-4);
        /* pulled to the tolerance's distance from the edge: 1 px (0.3 mm) outside it */
        double r = hypot((double)pulled[2 * k] - 32, (double)pulled[2 * k + 1] - 32);
        assert_near(r, 21.0, 0.01);
    }
    /* a trace 4 px inside the edge (in the wound): negative offsets */
    circle_px(trace, NT, 32, 32, 16);
    assert_int_equal(pde_wound_trace_offsets(&s, trace, NT, edge, NE, PDE_R(0.3), off, pulled, &ti), 0);
    assert_near(ti.mean_mm, -4 * mmpx, chord + 1e-4);
    assert_near(ti.max_mm, 4 * mmpx, chord + 1e-4);
    /* within the tolerance: nothing counts as off, nothing moves */
    assert_int_equal(pde_wound_trace_offsets(&s, trace, NT, edge, NE, PDE_R(2.0), off, pulled, &ti), 0);
    assert_int_equal(ti.moved, 0);
    assert_near(ti.off_fraction, 0.0, 0.0);
    for (int k = 0; k < 2 * NT; k++) {
        assert_true(pulled[k] == trace[k]);
    }
    /* refusals */
    assert_int_equal(pde_wound_trace_offsets(&s, trace, 2, edge, NE, PDE_R(0.3), NULL, NULL, &ti), PDE_EINVAL);
    assert_int_equal(pde_wound_trace_offsets(&s, trace, NT, edge, NE, PDE_R(-1), NULL, NULL, &ti), PDE_EINVAL);
    trace[7] = (pde_real)NAN;
    assert_int_equal(pde_wound_trace_offsets(&s, trace, NT, edge, NE, PDE_R(0.3), NULL, NULL, &ti), PDE_EDOM);
    circle_px(trace, NT, 32, 32, 16);
    for (int k = 0; k < 3 * W * H; k++) {
        xyz[k] = (pde_real)NAN;
    }
    assert_int_equal(pde_wound_trace_offsets(&s, trace, NT, edge, NE, PDE_R(0.3), NULL, NULL, &ti), PDE_EEMPTY);
    free(xyz);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_margin_check_accepts_simple_polygons_in_either_orientation),
        cmocka_unit_test(test_margin_check_rejects_bad_polygons_with_their_codes),
        cmocka_unit_test(test_coverage_is_the_exact_clipped_area_of_every_pixel),
        cmocka_unit_test(test_margin_mask_labels_inside_and_two_rings),
        cmocka_unit_test(test_lifted_margin_lies_on_the_lid_with_a_point_at_every_crossing),
        cmocka_unit_test(test_half_ellipsoid_in_a_plane_gives_its_area_volume_and_extent),
        cmocka_unit_test(test_tilted_bowl_gives_cap_area_volume_and_bed_area),
        cmocka_unit_test(test_cylinder_cavity_volume_is_exact_where_depth_times_area_overstates),
        cmocka_unit_test(test_raised_volume_is_reported_separately_from_the_cavity),
        cmocka_unit_test(test_volume_sd_matches_the_scatter_of_noisy_beds),
        cmocka_unit_test(test_averaged_max_depth_is_robust_and_its_sd_is_the_averages),
        cmocka_unit_test(test_measure_refuses_inputs_it_cannot_measure),
        cmocka_unit_test(test_auto_margin_finds_a_cavity_below_the_skin),
        cmocka_unit_test(test_auto_margin_finds_a_shallow_wound_by_its_reflectance),
        cmocka_unit_test(test_auto_margin_says_why_it_found_nothing),
        cmocka_unit_test(test_ruler_figures_follow_their_definitions),
        cmocka_unit_test(test_trace_offsets_measure_the_distance_to_the_edge_in_mm),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
