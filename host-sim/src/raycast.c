/*
 * Ray casting with a grid of depth lower bounds (see sim/raycast.h).
 */
#include "sim/raycast.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define CELL_MM 0.25

struct sim_caster {
    const sim_scene *sc;
    double level_top;   /* shell entry level: <= min D (0 without raised parts) */
    double level_bot;   /* > max D */
    double cell;        /* grid cell, mm */
    double step;        /* ray step: at most one cell of (s, t) motion */
    double slack;       /* bound of the concavity of h along one step */
    double g0;          /* grid origin (s and t), mm */
    int n;              /* cells per side */
    float *lo;          /* n * n: lower bound of D over the cell's 3x3 neighbourhood */
    double feature_r;   /* D = 0 for r > feature_r */
};

long sim_caster_cells(const sim_caster *c)
{
    return (long)c->n * c->n;
}

sim_caster *sim_caster_create(const sim_scene *sc)
{
    sim_caster *c = calloc(1, sizeof *c);
    if (c == NULL) {
        return NULL;
    }
    c->sc = sc;
    c->level_top = sc->d.d_min < 0 ? sc->d.d_min - 1e-3 : 0.0;
    c->level_bot = sc->d.d_max + 1e-3;
    c->cell = CELL_MM;
    c->feature_r = sc->d.r_max;
    if (sc->margin.kind == SIM_MARGIN_NONE) {
        c->n = 0;
        c->step = 1.0;
        return c;
    }
    double speed = sim_param_speed(sc, c->level_top, c->level_bot, sc->d.r_max);
    c->step = c->cell / speed;
    double rmin_curv = 1e9;
    if (sc->surface.kind == SIM_SURFACE_CYLINDER) {
        rmin_curv = sc->surface.radius_mm - c->level_bot;
    } else if (sc->surface.kind == SIM_SURFACE_HEEL) {
        rmin_curv = sc->surface.across_mm - c->level_bot;
    }
    c->slack = c->step * c->step / (8.0 * rmin_curv) + 2e-4;
    /* grid covering |s|, |t| <= r_max + 2 cells */
    c->n = 2 * ((int)ceil(sc->d.r_max / c->cell) + 2);
    c->g0 = -0.5 * c->n * c->cell;
    int n = c->n, ns = 4 * n + 1;
    float *samp = malloc(sizeof(float) * (size_t)ns * (size_t)ns);
    float *cmin = malloc(sizeof(float) * (size_t)n * (size_t)n);
    c->lo = malloc(sizeof(float) * (size_t)n * (size_t)n);
    if (samp == NULL || cmin == NULL || c->lo == NULL) {
        free(samp);
        free(cmin);
        sim_caster_destroy(c);
        return NULL;
    }
    double q = c->cell / 4.0;
    for (int j = 0; j < ns; j++) {
        for (int i = 0; i < ns; i++) {
            samp[(size_t)j * ns + i] = (float)sim_depth(sc, c->g0 + i * q, c->g0 + j * q, NULL, NULL);
        }
    }
    for (int cj = 0; cj < n; cj++) {
        for (int ci = 0; ci < n; ci++) {
            double mn = INFINITY, mx = -INFINITY;
            for (int j = 0; j <= 4; j++) {
                for (int i = 0; i <= 4; i++) {
                    double v = samp[(size_t)(4 * cj + j) * ns + (4 * ci + i)];
                    mn = v < mn ? v : mn;
                    mx = v > mx ? v : mx;
                }
            }
            /* a smooth D dips below its 5x5 samples by much less than a quarter of
             * their spread (see the header); concave walls have their minimum on
             * the sampled boundary */
            cmin[(size_t)cj * n + ci] = (float)(mn - 0.25 * (mx - mn) - 1e-3);
        }
    }
    for (int cj = 0; cj < n; cj++) {
        for (int ci = 0; ci < n; ci++) {
            float m = INFINITY;
            for (int dj = -1; dj <= 1; dj++) {
                for (int di = -1; di <= 1; di++) {
                    int x = ci + di, y = cj + dj;
                    float v = (x < 0 || y < 0 || x >= n || y >= n) ? 0.0f : cmin[(size_t)y * n + x];
                    m = v < m ? v : m;
                }
            }
            c->lo[(size_t)cj * n + ci] = m;
        }
    }
    free(samp);
    free(cmin);
    return c;
}

void sim_caster_destroy(sim_caster *c)
{
    if (c != NULL) {
        free(c->lo);
        free(c);
    }
}

static inline double lower_bound(const sim_caster *c, double s, double t)
{
    if (c->n == 0) {
        return 0.0;
    }
    int i = (int)floor((s - c->g0) / c->cell), j = (int)floor((t - c->g0) / c->cell);
    if (i < 0 || j < 0 || i >= c->n || j >= c->n) {
        return 0.0;
    }
    return c->lo[(size_t)j * c->n + i];
}

/* ---- entering a level surface h = level ------------------------------------------------ */

/* First lambda > 0 where the ray reaches h = level (from h < level), and (cylinder)
 * where it leaves again; *exit = INFINITY when unknown or never. */
static bool enter_level(const sim_scene *sc, const double O[3], const double d[3], double level,
                        double *lambda, double *exit)
{
    *exit = INFINITY;
    switch (sc->surface.kind) {
    case SIM_SURFACE_PLANE: {
        /* h = -(Oz + lambda dz) */
        if (!(d[2] < 0)) {
            return false;
        }
        double l = (-level - O[2]) / d[2];
        if (!(l > 0)) {
            return false;
        }
        *lambda = l;
        return true;
    }
    case SIM_SURFACE_CYLINDER: {
        double R = sc->surface.radius_mm, rr = R - level;
        double ox = O[0], oz = O[2] + R;
        double a = d[0] * d[0] + d[2] * d[2];
        double b = 2.0 * (ox * d[0] + oz * d[2]);
        double cc = ox * ox + oz * oz - rr * rr;
        if (!(a > 1e-300)) {
            return false;
        }
        double disc = b * b - 4.0 * a * cc;
        if (!(disc >= 0)) {
            return false;
        }
        double sq = sqrt(disc);
        /* numerically stable roots */
        double qq = -0.5 * (b + (b >= 0 ? sq : -sq));
        double r1 = qq / a, r2 = qq != 0 ? cc / qq : r1;
        double l1 = fmin(r1, r2), l2 = fmax(r1, r2);
        if (!(l1 > 0)) {
            return false; /* camera inside, or the cylinder behind */
        }
        *lambda = l1;
        *exit = l2;
        return true;
    }
    case SIM_SURFACE_HEEL: {
        double r = sc->surface.across_mm, c = sc->surface.along_mm, Rm = c - r;
        double target = r - level;
        /* the level surface lies inside the ball of radius Rm + target about the main
         * axis' centre (0, 0, -c): start there, give up where the ray leaves it */
        double oc[3] = {O[0], O[1], O[2] + c}, rb = Rm + target + 1e-6;
        double bq = oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2];
        double cq = oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2] - rb * rb;
        double disc = bq * bq - cq;
        if (!(disc >= 0)) {
            return false;
        }
        double sq = sqrt(disc);
        double l = -bq - sq, lend = -bq + sq;
        if (!(lend > 0)) {
            return false;
        }
        if (l < 0) {
            l = 0;
        }
        /* sphere tracing (the tube distance is exact), then Newton once close: at
         * oblique incidence sphere tracing alone converges only linearly */
        double lpos = l;
        for (int it = 0; it < 200; it++) {
            double X0 = O[0] + l * d[0], X1 = O[1] + l * d[1], X2 = O[2] + l * d[2] + c;
            double q = sqrt(X1 * X1 + X2 * X2);
            double a = q - Rm;
            double rt = sqrt(a * a + X0 * X0);
            double sdf = rt - target;
            if (fabs(sdf) < 1e-9) {
                *lambda = l;
                return true;
            }
            if (sdf < 0) {
                if (it == 0) {
                    return false; /* started inside */
                }
                /* overshot: bisect back towards the last point outside */
                l = 0.5 * (l + lpos);
                continue;
            }
            lpos = l;
            double step = sdf;
            if (sdf < 1.0 && q > 1e-12 && rt > 1e-12) {
                /* d sdf / d lambda = grad rt . d */
                double gq1 = X1 / q, gq2 = X2 / q;
                double der = (a * (gq1 * d[1] + gq2 * d[2]) + X0 * d[0]) / rt;
                if (der < -0.02) {
                    step = -sdf / der;
                }
            }
            l += step;
            if (l > lend) {
                return false;
            }
        }
        return false;
    }
    }
    return false;
}

/* ---- marching ----------------------------------------------------------------------------- */

typedef struct probe {
    double l, X[3], s, t, h, F, D, rho;
    bool ok;
} probe;

static void eval_at(const sim_caster *c, const double O[3], const double d[3], double l, bool need_F,
                    probe *p)
{
    p->l = l;
    for (int i = 0; i < 3; i++) {
        p->X[i] = O[i] + l * d[i];
    }
    p->ok = sim_local(c->sc, p->X, &p->s, &p->t, &p->h, NULL);
    if (need_F && p->ok) {
        p->D = sim_depth(c->sc, p->s, p->t, NULL, &p->rho);
        p->F = p->h - p->D;
    } else {
        p->D = 0;
        p->rho = INFINITY;
        p->F = p->ok ? p->h : -1.0;
    }
}

static void finish_hit(const sim_caster *c, const probe *p, sim_hit *hit)
{
    hit->lambda = p->l;
    memcpy(hit->X, p->X, sizeof p->X);
    hit->s = p->s;
    hit->t = p->t;
    double g[9], gD[2];
    double s, t, h;
    sim_local(c->sc, p->X, &s, &t, &h, g);
    hit->h = h;
    hit->D = sim_depth(c->sc, s, t, gD, &hit->rho);
    /* outward normal = -grad F = grad D - grad h, grad D = D_s grad s + D_t grad t */
    double n[3];
    for (int i = 0; i < 3; i++) {
        n[i] = gD[0] * g[i] + gD[1] * g[3 + i] - g[6 + i];
    }
    double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int i = 0; i < 3; i++) {
        hit->n[i] = n[i] / l;
    }
}

/* Illinois refinement of F = 0 between a (F < 0) and b (F >= 0) */
static void refine(const sim_caster *c, const double O[3], const double d[3], probe a, probe b,
                   probe *out)
{
    int side = 0;
    for (int it = 0; it < 80 && b.l - a.l > 1e-6 && fabs(b.F) > 1e-9; it++) {
        double fa = a.F, fb = b.F;
        double l = (fb - fa) != 0 ? a.l - fa * (b.l - a.l) / (fb - fa) : 0.5 * (a.l + b.l);
        /* stay strictly inside; bisect when the secant leaves the bracket */
        if (!(l > a.l && l < b.l)) {
            l = 0.5 * (a.l + b.l);
        }
        probe m;
        eval_at(c, O, d, l, true, &m);
        if (!m.ok) {
            break;
        }
        if (m.F >= 0) {
            b = m;
            if (side == 1) {
                a.F *= 0.5;
            }
            side = 1;
        } else {
            a = m;
            if (side == -1) {
                b.F *= 0.5;
            }
            side = -1;
        }
    }
    /* report the point on the tissue side (F >= 0), recomputing F exactly */
    eval_at(c, O, d, b.l, true, out);
}

/* Marches from la (where F < 0) to lb; returns true at the first F >= tol (refined to
 * the crossing when tol is 0). Stops (false) when the ray rises above level_top after
 * la (it left the shell). */
static bool march(const sim_caster *c, const double O[3], const double d[3], double la, double lb,
                  double tol, probe *hitp)
{
    probe cur;
    eval_at(c, O, d, la, true, &cur);
    if (!cur.ok) {
        return false;
    }
    if (cur.F >= tol) {
        *hitp = cur;
        return true;
    }
    bool cur_has_F = true;
    /* steps: at most one cell of (s, t) motion, from the ray's slant to the local
     * normal (with room for the normal to turn along a short march) */
    double lat = 1.0;
    {
        double g[9], s0, t0, h0;
        if (sim_local(c->sc, cur.X, &s0, &t0, &h0, g)) {
            double gl = sqrt(g[6] * g[6] + g[7] * g[7] + g[8] * g[8]);
            double cz = -(g[6] * d[0] + g[7] * d[1] + g[8] * d[2]) / gl; /* cos to -grad h */
            double sn = sqrt(fmax(0.0, 1.0 - cz * cz));
            lat = fmin(1.0, 1.2 * sn + 0.05);
        }
    }
    const double step = fmin(2.0, c->step / lat);
    const double sub = fmin(0.25, 0.2 * c->step / lat);
    const int nsub = (int)ceil(step / sub);
    for (int guard = 0; guard < 200000 && cur.l < lb; guard++) {
        double ln = cur.l + step;
        if (ln > lb) {
            ln = lb;
        }
        probe nx;
        eval_at(c, O, d, ln, false, &nx);
        if (!nx.ok) {
            return false;
        }
        double hmax = fmax(cur.h, nx.h) + c->slack;
        if (hmax < lower_bound(c, cur.s, cur.t)) {
            /* the whole step stays above the bed: skip it */
            if (nx.h < c->level_top - 1e-9 && nx.h < cur.h) {
                return false; /* rising out of the shell */
            }
            cur = nx;
            cur_has_F = false;
            continue;
        }
        probe prev = cur;
        if (!cur_has_F) {
            eval_at(c, O, d, cur.l, true, &prev);
        }
        for (int k = 1; k <= nsub; k++) {
            probe p;
            double l = k == nsub ? ln : cur.l + (ln - cur.l) * k / nsub;
            eval_at(c, O, d, l, true, &p);
            if (!p.ok) {
                return false;
            }
            if (p.F >= tol) {
                if (tol > 0) {
                    *hitp = p;
                } else {
                    refine(c, O, d, prev, p, hitp);
                }
                return true;
            }
            prev = p;
        }
        if (prev.h < c->level_top - 1e-9 && prev.h < cur.h) {
            return false;
        }
        cur = prev;
        cur_has_F = true;
    }
    return false;
}

bool sim_cast(const sim_caster *c, const double O[3], const double d[3], sim_hit *hit)
{
    const sim_scene *sc = c->sc;
    double la, ea;
    if (!enter_level(sc, O, d, c->level_top, &la, &ea)) {
        return false;
    }
    probe p;
    eval_at(c, O, d, la, false, &p);
    if (!p.ok) {
        return false;
    }
    double r2 = p.s * p.s + p.t * p.t;
    if (c->n == 0 || r2 > (c->feature_r + 1.0) * (c->feature_r + 1.0)) {
        /* far from the wound: the lid */
        if (c->level_top == 0.0) {
            finish_hit(c, &p, hit);
            return true;
        }
        double l0, e0;
        if (enter_level(sc, O, d, 0.0, &l0, &e0)) {
            probe q;
            eval_at(c, O, d, l0, false, &q);
            double seg = l0 - la;
            double rq = c->feature_r + 1.0 + seg;
            if (q.ok && q.s * q.s + q.t * q.t > rq * rq && r2 > rq * rq) {
                finish_hit(c, &q, hit);
                return true;
            }
        }
    }
    double lb, eb;
    if (!enter_level(sc, O, d, c->level_bot, &lb, &eb)) {
        lb = isfinite(ea) ? ea : la + 200.0;
    }
    probe hp;
    if (!march(c, O, d, la, lb + 1e-6, 0.0, &hp)) {
        return false;
    }
    finish_hit(c, &hp, hit);
    return true;
}

bool sim_shadowed(const sim_caster *c, const sim_hit *hit, const double L[3])
{
    double d[3] = {L[0] - hit->X[0], L[1] - hit->X[1], L[2] - hit->X[2]};
    double dist = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (int i = 0; i < 3; i++) {
        d[i] /= dist;
    }
    double ndl = hit->n[0] * d[0] + hit->n[1] * d[1] + hit->n[2] * d[2];
    if (!(ndl > 1e-3)) {
        return true; /* attached shadow */
    }
    /* the lid is convex: away from raised features a point on the lid sees all of
     * the space above it */
    double r2 = hit->s * hit->s + hit->t * hit->t;
    if (c->level_top == 0.0 && (c->n == 0 || r2 > c->feature_r * c->feature_r) && hit->h <= 1e-9) {
        return false;
    }
    probe hp;
    double start = 0.01;
    return march(c, hit->X, d, start, dist, 1e-6, &hp);
}
