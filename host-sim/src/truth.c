/*
 * Ground-truth metrics of a scene, from its geometry: closed forms where they exist,
 * otherwise quadrature in the wound's polar coordinates (see sim/truth.h).
 */
#include "sim/util.h"
#include "sim/truth.h"
#include "sim/rng.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "pdecore/camera.h"
#include "pdecore/linalg.h"

double *sim_metric_ptr(sim_metrics *m, int i)
{
    return i >= 0 && i < SIM_NMETRICS ? pde_metric_at(m, i) : NULL;
}

double sim_metric_get(const sim_metrics *m, int i)
{
    return *sim_metric_ptr((sim_metrics *)m, i);
}

const char *sim_metric_key(int i)
{
    return i >= 0 && i < SIM_NMETRICS ? pde_metric_keys[i] : NULL;
}

/* ---- Carlson's symmetric elliptic integrals ------------------------------------------ */

static double carlson_rf(double x, double y, double z)
{
    for (int it = 0; it < 100; it++) {
        double mu = (x + y + z) / 3.0;
        double dx = 1.0 - x / mu, dy = 1.0 - y / mu, dz = 1.0 - z / mu;
        double dev = fmax(fabs(dx), fmax(fabs(dy), fabs(dz)));
        if (dev < 1e-3) {
            double e2 = dx * dy - dz * dz, e3 = dx * dy * dz;
            return (1.0 + (e2 / 24.0 - 0.1 - 3.0 * e3 / 44.0) * e2 + e3 / 14.0) / sqrt(mu);
        }
        double sx = sqrt(x), sy = sqrt(y), sz = sqrt(z);
        double lam = sx * (sy + sz) + sy * sz;
        x = 0.25 * (x + lam);
        y = 0.25 * (y + lam);
        z = 0.25 * (z + lam);
    }
    return NAN;
}

static double carlson_rd(double x, double y, double z)
{
    double sum = 0.0, fac = 1.0;
    for (int it = 0; it < 100; it++) {
        double mu = 0.2 * (x + y + 3.0 * z);
        double dx = (mu - x) / mu, dy = (mu - y) / mu, dz = (mu - z) / mu;
        double dev = fmax(fabs(dx), fmax(fabs(dy), fabs(dz)));
        if (dev < 1e-3) {
            const double C1 = 3.0 / 14.0, C2 = 1.0 / 6.0, C3 = 9.0 / 22.0, C4 = 3.0 / 26.0;
            const double C5 = 0.25 * C3, C6 = 1.5 * C4;
            double ea = dx * dy, eb = dz * dz, ec = ea - eb, ed = ea - 6.0 * eb, ee = ed + ec + ec;
            double series = 1.0 + ed * (-C1 + C5 * ed - C6 * dz * ee) +
                            dz * (C2 * ee + dz * (-C3 * ec + dz * C4 * ea));
            return 3.0 * sum + fac * series / (mu * sqrt(mu));
        }
        double sx = sqrt(x), sy = sqrt(y), sz = sqrt(z);
        double lam = sx * (sy + sz) + sy * sz;
        sum += fac / (sz * (z + lam));
        fac *= 0.25;
        x = 0.25 * (x + lam);
        y = 0.25 * (y + lam);
        z = 0.25 * (z + lam);
    }
    return NAN;
}

double sim_ellip_e(double k)
{
    double k2 = k * k;
    return carlson_rf(0.0, 1.0 - k2, 1.0) - k2 / 3.0 * carlson_rd(0.0, 1.0 - k2, 1.0);
}

double sim_ellipsoid_area(double a, double b, double c)
{
    /* sort a >= b >= c */
    double v[3] = {a, b, c};
    for (int i = 0; i < 3; i++) {
        for (int j = i + 1; j < 3; j++) {
            if (v[j] > v[i]) {
                double tmp = v[i];
                v[i] = v[j];
                v[j] = tmp;
            }
        }
    }
    a = v[0];
    b = v[1];
    c = v[2];
    if (a - c <= 1e-12 * a) {
        return 4.0 * M_PI * a * a;
    }
    /* Legendre: S = 2 pi c^2 + 2 pi a b / sin(phi) (E(phi, k) sin^2 phi + F(phi, k) cos^2 phi) */
    double cphi = c / a, sphi = sqrt(1.0 - cphi * cphi);
    double k2 = a * a * (b * b - c * c) / (b * b * (a * a - c * c));
    double x = cphi * cphi, y = 1.0 - k2 * sphi * sphi;
    double rf = carlson_rf(x, y, 1.0), rd = carlson_rd(x, y, 1.0);
    double F = sphi * rf;
    double E = sphi * rf - k2 * sphi * sphi * sphi * rd / 3.0;
    return 2.0 * M_PI * c * c + 2.0 * M_PI * a * b / sphi * (E * sphi * sphi + F * cphi * cphi);
}

/* ---- closed forms ----------------------------------------------------------------------- */

/* moments of a profile: m1 = int_0^1 (p/C) rho drho, m2 = int_0^1 (p/C)^2 rho drho */
static void profile_moments(const sim_profile *pf, double *m1, double *m2)
{
    double f = pf->kind == SIM_PROFILE_CRATER ? pf->floor : 0.0;
    *m1 = f * f / 2.0 + (1.0 - f) * (f * M_PI / 4.0 + (1.0 - f) / 3.0);
    *m2 = f * f / 2.0 + (1.0 - f) * (2.0 * f / 3.0 + (1.0 - f) / 4.0);
}

unsigned sim_truth_closed_form(const sim_scene *sc, sim_metrics *m)
{
    memset(m, 0, sizeof *m);
    if (sc->margin.kind == SIM_MARGIN_NONE) {
        return (1u << SIM_NMETRICS) - 1u;
    }
    if (sc->margin.kind != SIM_MARGIN_ELLIPSE || sc->surface.kind == SIM_SURFACE_HEEL) {
        return 0;
    }
    double A = sc->margin.a_mm, B = sc->margin.b_mm, C = sc->profile.depth_mm;
    double amax = fmax(A, B), amin = fmin(A, B);
    bool plane = sc->surface.kind == SIM_SURFACE_PLANE;
    bool gran = sc->profile.granulation_mm > 0;
    unsigned mask = 0;
    /* the plane and the cylinder are developable: (s, t) are isometric coordinates */
    m->area_mm2 = M_PI * A * B;
    m->perimeter_mm = 4.0 * amax * sim_ellip_e(sqrt(1.0 - (amin / amax) * (amin / amax)));
    mask |= SIM_CLOSED_AREA | SIM_CLOSED_PERIMETER;
    if (plane) {
        m->projected_area_mm2 = m->area_mm2;
        m->length_mm = 2.0 * amax;
        m->width_mm = 2.0 * amin;
        mask |= SIM_CLOSED_PROJECTED | SIM_CLOSED_LENGTH | SIM_CLOSED_WIDTH;
    }
    if (gran) {
        return mask;
    }
    double m1, m2;
    profile_moments(&sc->profile, &m1, &m2);
    if (sc->profile.kind == SIM_PROFILE_SLOPE) {
        if (!plane) {
            return mask;
        }
        /* the slope term integrates to zero over the centrally symmetric ellipse */
        m->volume_mm3 = 2.0 * M_PI * A * B * C / (3.0 * (1.0 + fabs(sc->profile.slope)));
    } else {
        m->volume_mm3 = 2.0 * M_PI * A * B * C * m1;
        if (!plane) {
            m->volume_mm3 -= 2.0 * M_PI * A * B * C * C * m2 / (2.0 * sc->surface.radius_mm);
        }
        m->max_depth_mm = C;
        mask |= SIM_CLOSED_MAXDEPTH;
        if (plane && sc->profile.kind == SIM_PROFILE_BOWL) {
            m->bed_area_mm2 = 0.5 * sim_ellipsoid_area(A, B, C);
            mask |= SIM_CLOSED_BED;
        }
    }
    m->raised_volume_mm3 = 0;
    m->mean_depth_mm = m->volume_mm3 / m->area_mm2;
    mask |= SIM_CLOSED_VOLUME | SIM_CLOSED_RAISED | SIM_CLOSED_MEANDEPTH;
    return mask;
}

/* ---- geometry helpers ------------------------------------------------------------------ */

void sim_margin_point(const sim_scene *sc, double phi, double X[3], double dX[3])
{
    double rm, drm;
    sim_margin_radius(sc, phi, &rm, &drm);
    double c = cos(phi), s = sin(phi);
    sim_lid L;
    sim_lid_eval(sc, rm * c, rm * s, &L);
    double ds = drm * c - rm * s, dt = drm * s + rm * c;
    for (int i = 0; i < 3; i++) {
        X[i] = L.P[i];
        if (dX != NULL) {
            dX[i] = L.Ps[i] * ds + L.Pt[i] * dt;
        }
    }
}

/* Gauss-Legendre nodes and weights on [0, 1] */
static void gauss_legendre(int n, double *x, double *w)
{
    for (int i = 0; i < n; i++) {
        double z = cos(M_PI * (i + 0.75) / (n + 0.5)), dp = 1;
        for (int it = 0; it < 100; it++) {
            double p0 = 1, p1 = z;
            for (int k = 2; k <= n; k++) {
                double p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
                p0 = p1;
                p1 = p2;
            }
            dp = n * (z * p1 - p0) / (z * z - 1.0);
            double dz = p1 / dp;
            z -= dz;
            if (fabs(dz) < 1e-16) {
                break;
            }
        }
        x[i] = 0.5 * (1.0 - z);
        w[i] = 1.0 / ((1.0 - z * z) * dp * dp);
    }
}

/* golden-section maximisation of f on [a, b] */
typedef double (*fn1)(const void *ctx, double x);
static double golden_max(fn1 f, const void *ctx, double a, double b, double *xbest)
{
    const double g = 0.6180339887498949;
    double c = b - g * (b - a), d = a + g * (b - a);
    double fc = f(ctx, c), fd = f(ctx, d);
    for (int it = 0; it < 200 && fabs(b - a) > 1e-14; it++) {
        if (fc > fd) {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(ctx, c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(ctx, d);
        }
    }
    double x = 0.5 * (a + b);
    *xbest = x;
    return f(ctx, x);
}

typedef struct chord_ctx {
    const sim_scene *sc;
    double fixed[3];
    double dir[3];
    double sign;
} chord_ctx;

static double chord_fn(const void *vctx, double phi)
{
    const chord_ctx *c = vctx;
    double X[3];
    sim_margin_point(c->sc, phi, X, NULL);
    double d[3] = {X[0] - c->fixed[0], X[1] - c->fixed[1], X[2] - c->fixed[2]};
    return sim_dot3(d, d);
}

static double extent_fn(const void *vctx, double phi)
{
    const chord_ctx *c = vctx;
    double X[3];
    sim_margin_point(c->sc, phi, X, NULL);
    return c->sign * sim_dot3(X, c->dir);
}

/* ---- the numerical truth ------------------------------------------------------------------ */

/* stated errors: relative to the value, plus an absolute floor (see the header) */
/* measured (tests/sim/test_truth.c, every built-in scene, resolution 4 against 8):
 * step halving changes the smooth metrics by < 2e-9 relative; volume and raised
 * volume, whose integrand has a kink where raised granulation crosses the lid, by
 * 1e-7 and 2e-5 relative. The stated errors keep a factor of at least 5 above that. */
static const double g_err_rel[SIM_NMETRICS] = {1e-6, 1e-6, 1e-6, 1e-6, 1e-4, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6};
static const double g_err_abs[SIM_NMETRICS] = {1e-6, 1e-6, 1e-6, 1e-5, 1e-5, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6};

static double depth_at(const sim_scene *sc, double s, double t)
{
    return sim_depth(sc, s, t, NULL, NULL);
}

static void refine_max_depth(const sim_scene *sc, double *s, double *t, double *D, double step)
{
    while (step > 1e-10) {
        bool moved = false;
        const double dirs[8][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {-1, -1}, {1, -1}, {-1, 1}};
        for (int k = 0; k < 8; k++) {
            double s2 = *s + step * dirs[k][0], t2 = *t + step * dirs[k][1];
            double D2 = depth_at(sc, s2, t2);
            if (D2 > *D) {
                *s = s2;
                *t = t2;
                *D = D2;
                moved = true;
            }
        }
        if (!moved) {
            step *= 0.5;
        }
    }
}

int sim_truth_compute(const sim_scene *sc, int res, unsigned flags, sim_truth *out)
{
    memset(out, 0, sizeof *out);
    if (!sc->d.prepared || res < 1 || res > 64) {
        return -1;
    }
    out->resolution = res;
    out->plane_normal[2] = 1.0;
    if (sc->margin.kind == SIM_MARGIN_NONE) {
        out->closed = (1u << SIM_NMETRICS) - 1u;
        return 0;
    }
    const int nphi = 256 * res, npanel = 8 * res, ngl = 8;
    double glx[8], glw[8];
    gauss_legendre(ngl, glx, glw);
    double *cph = malloc(sizeof(double) * 4 * (size_t)nphi);
    if (cph == NULL) {
        return -1;
    }
    double *sph = cph + nphi, *rmv = sph + nphi, *drmv = rmv + nphi;
    for (int j = 0; j < nphi; j++) {
        double phi = 2.0 * M_PI * j / nphi;
        cph[j] = cos(phi);
        sph[j] = sin(phi);
        sim_margin_radius(sc, phi, &rmv[j], &drmv[j]);
    }
    const double dphi = 2.0 * M_PI / nphi;

    /* radial pieces: [rho0, rho1], singular at rho1 (square-root wall) or regular */
    struct { double r0, r1; bool sing; } piece[2];
    int npiece = 0;
    if (sc->profile.kind == SIM_PROFILE_CRATER && sc->profile.floor > 0) {
        piece[npiece].r0 = 0;
        piece[npiece].r1 = sc->profile.floor;
        piece[npiece++].sing = false;
        piece[npiece].r0 = sc->profile.floor;
        piece[npiece].r1 = 1;
        piece[npiece++].sing = true;
    } else {
        piece[npiece].r0 = 0;
        piece[npiece].r1 = 1;
        piece[npiece++].sing = true;
    }

    double area = 0, vol = 0, raised = 0, bed = 0;
    double best_D = -INFINITY, best_s = 0, best_t = 0;
    for (int pc = 0; pc < npiece; pc++) {
        double r0 = piece[pc].r0, span = piece[pc].r1 - piece[pc].r0;
        for (int p = 0; p < npanel; p++) {
            for (int g = 0; g < ngl; g++) {
                double w = (p + glx[g]) / npanel, ww = glw[g] / npanel;
                double rho, drho;
                if (piece[pc].sing) {
                    rho = r0 + span * (1.0 - (1.0 - w) * (1.0 - w));
                    drho = span * 2.0 * (1.0 - w);
                } else {
                    rho = r0 + span * w;
                    drho = span;
                }
                double wq = ww * drho * dphi;
                for (int j = 0; j < nphi; j++) {
                    double c = cph[j], s = sph[j], rm = rmv[j], drm = drmv[j];
                    double ps = rho * rm * c, pt = rho * rm * s;
                    double s_r = rm * c, t_r = rm * s;
                    double s_p = rho * (drm * c - rm * s), t_p = rho * (drm * s + rm * c);
                    double jac = rho * rm * rm;
                    double grho[2] = {c / rm + drm / (rm * rm) * s, s / rm - drm / (rm * rm) * c};
                    double gD[2];
                    double D = sim_depth_rho(sc, ps, pt, rho, grho, gD);
                    sim_lid L;
                    sim_lid_eval(sc, ps, pt, &L);
                    double dA = L.J * jac * wq;
                    area += dA;
                    double f = D - L.H * D * D + L.K * D * D * D / 3.0;
                    if (f > 0) {
                        vol += f * dA;
                    } else {
                        raised -= f * dA;
                    }
                    double Bs[3], Bt[3], Br[3], Bp[3], nn[3];
                    for (int i = 0; i < 3; i++) {
                        Bs[i] = L.Ps[i] - gD[0] * L.N[i] - D * L.Ns[i];
                        Bt[i] = L.Pt[i] - gD[1] * L.N[i] - D * L.Nt[i];
                        Br[i] = Bs[i] * s_r + Bt[i] * t_r;
                        Bp[i] = Bs[i] * s_p + Bt[i] * t_p;
                    }
                    sim_cross3(Br, Bp, nn);
                    bed += sim_norm3(nn) * ww * drho * dphi;
                    if (D > best_D) {
                        best_D = D;
                        best_s = ps;
                        best_t = pt;
                    }
                }
            }
        }
    }
    free(cph);
    /* the centre is not a quadrature node: try it too */
    {
        double D0 = depth_at(sc, 0, 0);
        if (D0 >= best_D) {
            best_D = D0;
            best_s = best_t = 0;
        }
    }
    refine_max_depth(sc, &best_s, &best_t, &best_D, sc->d.r_max / (64.0 * res));
    {
        sim_lid L;
        sim_lid_eval(sc, best_s, best_t, &L);
        for (int i = 0; i < 3; i++) {
            out->deepest[i] = L.P[i] - best_D * L.N[i];
        }
    }

    /* margin: perimeter, least-squares plane, projected area */
    const int nm = 1024 * res;
    double (*M)[3] = malloc(sizeof(double[3]) * 2 * (size_t)nm);
    if (M == NULL) {
        return -1;
    }
    double (*dM)[3] = M + nm;
    double per = 0, cen[3] = {0, 0, 0};
    for (int j = 0; j < nm; j++) {
        sim_margin_point(sc, 2.0 * M_PI * j / nm, M[j], dM[j]);
        double sp = sim_norm3(dM[j]);
        per += sp;
        for (int i = 0; i < 3; i++) {
            cen[i] += M[j][i] * sp;
        }
    }
    for (int i = 0; i < 3; i++) {
        cen[i] /= per;
    }
    double cov[9] = {0};
    for (int j = 0; j < nm; j++) {
        double sp = sim_norm3(dM[j]);
        double d[3] = {M[j][0] - cen[0], M[j][1] - cen[1], M[j][2] - cen[2]};
        for (int a = 0; a < 3; a++) {
            for (int b = 0; b < 3; b++) {
                cov[3 * a + b] += d[a] * d[b] * sp;
            }
        }
    }
    double ev[3], V[9];
    pde_linalg_sym3_eig(cov, ev, V); /* pdecore/linalg: eigenvectors in the columns */
    int imin = 0;
    for (int i = 1; i < 3; i++) {
        if (ev[i] < ev[imin]) {
            imin = i;
        }
    }
    double nrm[3] = {V[imin], V[3 + imin], V[6 + imin]};
    if (nrm[2] < 0) {
        for (int i = 0; i < 3; i++) {
            nrm[i] = -nrm[i];
        }
    }
    double pa = 0;
    for (int j = 0; j < nm; j++) {
        double d[3] = {M[j][0] - cen[0], M[j][1] - cen[1], M[j][2] - cen[2]}, cr[3];
        sim_cross3(d, dM[j], cr);
        pa += sim_dot3(cr, nrm);
    }
    pa = fabs(0.5 * pa * 2.0 * M_PI / nm);
    per *= 2.0 * M_PI / nm;

    /* length: brute force over nl points, then coordinate ascent */
    const int nl = 256 * res;
    double best = -1;
    int bi = 0, bj = 0;
    for (int i = 0; i < nl; i++) {
        const double *a = M[i * (nm / nl)];
        for (int j = i + 1; j < nl; j++) {
            const double *b = M[j * (nm / nl)];
            double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
            double q = sim_dot3(d, d);
            if (q > best) {
                best = q;
                bi = i;
                bj = j;
            }
        }
    }
    free(M);
    double p1 = 2.0 * M_PI * bi / nl, p2 = 2.0 * M_PI * bj / nl, h = 2.0 * 2.0 * M_PI / nl;
    chord_ctx cc = {sc, {0, 0, 0}, {0, 0, 0}, 1.0};
    double X1[3], X2[3];
    for (int round = 0; round < 100; round++) {
        double o1 = p1, o2 = p2;
        sim_margin_point(sc, p2, cc.fixed, NULL);
        golden_max(chord_fn, &cc, p1 - h, p1 + h, &p1);
        sim_margin_point(sc, p1, cc.fixed, NULL);
        best = golden_max(chord_fn, &cc, p2 - h, p2 + h, &p2);
        if (fabs(p1 - o1) < 1e-13 && fabs(p2 - o2) < 1e-13) {
            break;
        }
    }
    sim_margin_point(sc, p1, X1, NULL);
    sim_margin_point(sc, p2, X2, NULL);
    double length = sqrt(best);
    memcpy(out->length_end[0], X1, sizeof X1);
    memcpy(out->length_end[1], X2, sizeof X2);

    /* width: extent along e_W = n x e_L in the least-squares plane */
    double eL[3] = {X2[0] - X1[0], X2[1] - X1[1], X2[2] - X1[2]};
    double dn = sim_dot3(eL, nrm);
    for (int i = 0; i < 3; i++) {
        eL[i] -= dn * nrm[i];
    }
    double nl2 = sim_norm3(eL);
    for (int i = 0; i < 3; i++) {
        eL[i] /= nl2;
    }
    double eW[3];
    sim_cross3(nrm, eL, eW);
    memcpy(cc.dir, eW, sizeof eW);
    double ext[2];
    for (int sgn = 0; sgn < 2; sgn++) {
        cc.sign = sgn == 0 ? 1.0 : -1.0;
        double bv = -INFINITY, bp = 0;
        for (int j = 0; j < nm; j++) {
            double phi = 2.0 * M_PI * j / nm;
            double v = extent_fn(&cc, phi);
            if (v > bv) {
                bv = v;
                bp = phi;
            }
        }
        double hh = 2.0 * 2.0 * M_PI / nm;
        ext[sgn] = golden_max(extent_fn, &cc, bp - hh, bp + hh, &bp);
    }
    double width = ext[0] + ext[1];

    out->m.area_mm2 = area;
    out->m.projected_area_mm2 = pa;
    out->m.bed_area_mm2 = bed;
    out->m.volume_mm3 = vol;
    out->m.raised_volume_mm3 = raised;
    out->m.max_depth_mm = best_D > 0 ? best_D : 0;
    out->m.mean_depth_mm = area > 0 ? vol / area : 0;
    out->m.perimeter_mm = per;
    out->m.length_mm = length;
    out->m.width_mm = width;
    memcpy(out->plane_point, cen, sizeof cen);
    memcpy(out->plane_normal, nrm, sizeof nrm);

    if (!(flags & SIM_TRUTH_NUMERIC)) {
        sim_metrics cf;
        unsigned mask = sim_truth_closed_form(sc, &cf);
        for (int i = 0; i < SIM_NMETRICS; i++) {
            if (mask & (1u << i)) {
                *sim_metric_ptr(&out->m, i) = sim_metric_get(&cf, i);
            }
        }
        out->closed = mask;
    }
    for (int i = 0; i < SIM_NMETRICS; i++) {
        double v = fabs(sim_metric_get(&out->m, i));
        *sim_metric_ptr(&out->err, i) =
            (out->closed & (1u << i)) ? 1e-9 * v + 1e-12 : g_err_rel[i] * v + g_err_abs[i];
    }
    return 0;
}

/* ---- image-space margin, outline, aim ------------------------------------------------------ */

static int project_skin(const sim_scene *sc, const double Xs[3], double px[2])
{
    double Xc[3];
    sim_skin_to_camera(sc, Xs, Xc);
    pde_real P[3] = {Xc[0], Xc[1], Xc[2]}, u, v;
    if (pde_lens_project(&sc->rig.camera, P, &u, &v) != 0) {
        px[0] = px[1] = NAN;
        return -1;
    }
    px[0] = u;
    px[1] = v;
    return 0;
}

void sim_margin_px(const sim_scene *sc, int n, double (*px)[2])
{
    for (int j = 0; j < n; j++) {
        double X[3];
        sim_margin_point(sc, 2.0 * M_PI * j / n, X, NULL);
        project_skin(sc, X, px[j]);
    }
}

void sim_outline_px(const sim_scene *sc, double sigma, uint64_t seed, int n, double (*px)[2])
{
    double *delta = calloc((size_t)n, sizeof(double));
    if (delta == NULL) {
        sim_margin_px(sc, n, px);
        return;
    }
    if (sigma > 0) {
        sim_rng r;
        sim_rng_seed(&r, seed);
        double a[13], b[13];
        for (int k = 1; k <= 12; k++) {
            a[k] = sim_rng_normal(&r) / k;
            b[k] = sim_rng_normal(&r) / k;
        }
        double ss = 0;
        for (int j = 0; j < n; j++) {
            double phi = 2.0 * M_PI * j / n, d = 0;
            for (int k = 1; k <= 12; k++) {
                d += a[k] * cos(k * phi) + b[k] * sin(k * phi);
            }
            delta[j] = d;
            ss += d * d;
        }
        double smooth = ss > 0 ? sqrt(ss / n) : 1.0;
        ss = 0;
        for (int j = 0; j < n; j++) {
            delta[j] = delta[j] / smooth + 0.2 * sim_rng_normal(&r);
            ss += delta[j] * delta[j];
        }
        double scale = sigma / sqrt(ss / n);
        for (int j = 0; j < n; j++) {
            delta[j] *= scale;
        }
    }
    for (int j = 0; j < n; j++) {
        double phi = 2.0 * M_PI * j / n, rm, drm;
        sim_margin_radius(sc, phi, &rm, &drm);
        double c = cos(phi), s = sin(phi);
        double ms = rm * c, mt = rm * s;
        double ts = drm * c - rm * s, tt = drm * s + rm * c, tl = hypot(ts, tt);
        /* outward normal in (s, t) of the counter-clockwise margin */
        double ns = tt / tl, nt = -ts / tl;
        sim_lid L;
        sim_lid_eval(sc, ms + delta[j] * ns, mt + delta[j] * nt, &L);
        project_skin(sc, L.P, px[j]);
    }
    free(delta);
}

int sim_aim_px(const sim_scene *sc, double aim[2], double axis[2])
{
    const double O[3] = {0, 0, 0}, E[3] = {0, 0.01, 0};
    double a[2], b[2];
    if (project_skin(sc, O, a) != 0 || project_skin(sc, E, b) != 0) {
        return -1;
    }
    double dx = b[0] - a[0], dy = b[1] - a[1], l = hypot(dx, dy);
    aim[0] = a[0];
    aim[1] = a[1];
    axis[0] = l > 0 ? dx / l : 0;
    axis[1] = l > 0 ? dy / l : -1;
    return 0;
}
