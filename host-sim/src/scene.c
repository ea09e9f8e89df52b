/*
 * Scenes: defaults, built-ins, validation and the geometry the renderer and the truth
 * integrate (lid, normal-offset coordinates, margin, depth profile, pose).
 */
#include "sim/util.h"
#include "sim/scene.h"
#include "sim/rng.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define DEG (3.14159265358979323846 / 180.0)

#define fail sim_fail

void sim_rig_default(pde_rig *rig)
{
    memset(rig, 0, sizeof *rig);
    rig->camera.width = 1280;
    rig->camera.height = 800;
    rig->camera.fx = rig->camera.fy = 1400.0;
    rig->camera.cx = 639.5;
    rig->camera.cy = 399.5;
    rig->projector.width = 1024;
    rig->projector.height = 768;
    rig->projector.fx = rig->projector.fy = 1200.0;
    rig->projector.cx = 511.5;
    rig->projector.cy = 383.5;
    /* projector 60 mm to the camera's right, turned 20 degrees towards it (about y) */
    double c = cos(20.0 * DEG), s = sin(20.0 * DEG);
    const double R[9] = {c, 0, s, 0, 1, 0, -s, 0, c};
    const double Cp[3] = {60.0, 0.0, 0.0};
    for (int i = 0; i < 9; i++) {
        rig->R[i] = R[i];
    }
    for (int i = 0; i < 3; i++) {
        rig->t[i] = -(R[3 * i] * Cp[0] + R[3 * i + 1] * Cp[1] + R[3 * i + 2] * Cp[2]);
    }
}

int sim_rig_named(const char *name, sim_scene *sc)
{
    if (strcmp(name, "default") == 0 || strcmp(name, "opencv46") == 0) {
        sim_rig_default(&sc->rig);
        sc->sensor.bit_depth = 10;
        sc->sensor.black_level = 16;
        if (name[0] == 'o') {
            const double kc[5] = {-0.08, 0.05, 0.0005, -0.0003, 0}, kp[5] = {0.03, -0.01, 0, 0, 0};
            for (int i = 0; i < 5; i++) {
                sc->rig.camera.dist[i] = kc[i];
                sc->rig.projector.dist[i] = kp[i];
            }
        }
        return 0;
    }
    if (strcmp(name, "real-gray") == 0) {
        sim_rig_default(&sc->rig);
        pde_lens *c = &sc->rig.camera, *p = &sc->rig.projector;
        c->width = 1688;
        c->height = 1352;
        c->fx = c->fy = 1400.0;
        c->cx = 843.5;
        c->cy = 675.5;
        p->width = 1824;
        p->height = 1140;
        p->fx = p->fy = 2800.0;
        p->cx = 911.5;
        p->cy = 569.5;
        sc->sensor.bit_depth = 8;
        sc->sensor.black_level = 2;
        return 0;
    }
    return -1;
}

const char *sim_rig_for(const char *patterns, int level)
{
    if (patterns != NULL && (strcmp(patterns, "real-gray") == 0 || strcmp(patterns, "opencv46") == 0)) {
        return patterns;
    }
    return level == 4 ? "opencv46" : NULL;
}

void sim_scene_default(sim_scene *sc)
{
    memset(sc, 0, sizeof *sc);
    snprintf(sc->name, sizeof sc->name, "custom");
    sc->seed = 1;
    sc->surface.kind = SIM_SURFACE_PLANE;
    sc->surface.radius_mm = 50.0;
    sc->surface.across_mm = 30.0;
    sc->surface.along_mm = 45.0;
    sc->margin.kind = SIM_MARGIN_NONE;
    sc->margin.a_mm = 15.0;
    sc->margin.b_mm = 10.0;
    sc->margin.angle_deg = 0.0;
    sc->margin.harmonics = 8;
    sc->margin.irregularity = 0.12;
    sc->profile.kind = SIM_PROFILE_BOWL;
    sc->profile.depth_mm = 5.0;
    sc->profile.floor = 0.5;
    sc->profile.slope = 0.5;
    sc->profile.slope_angle_deg = 0.0;
    sc->profile.granulation_mm = 0.0;
    sc->profile.granulation_cell_mm = 2.5;
    sc->pose.distance_mm = 150.0;
    sc->sensor.bit_depth = 10;
    sc->sensor.black_level = 16;
    sim_rig_default(&sc->rig);
}

/* ---- built-in scenes ------------------------------------------------------------------ */

typedef struct builtin {
    const char *name;
    const char *summary;
    void (*make)(sim_scene *sc);
} builtin;

static void mk_plane(sim_scene *sc)
{
    (void)sc;
}

static void mk_bowl_plane(sim_scene *sc)
{
    sc->margin.kind = SIM_MARGIN_ELLIPSE;
    sc->margin.a_mm = 15.0;
    sc->margin.b_mm = 10.0;
    sc->profile.kind = SIM_PROFILE_BOWL;
    sc->profile.depth_mm = 6.0;
}

static void mk_limb_ulcer(sim_scene *sc)
{
    sc->surface.kind = SIM_SURFACE_CYLINDER;
    sc->surface.radius_mm = 50.0;
    sc->margin.kind = SIM_MARGIN_IRREGULAR;
    sc->margin.a_mm = 18.0;
    sc->margin.b_mm = 12.0;
    sc->margin.angle_deg = 90.0;
    sc->margin.harmonics = 8;
    sc->margin.irregularity = 0.12;
    sc->profile.kind = SIM_PROFILE_SLOPE;
    sc->profile.depth_mm = 3.0;
    sc->profile.slope = 0.4;
    sc->profile.slope_angle_deg = 60.0;
    sc->profile.granulation_mm = 0.4;
    sc->profile.granulation_cell_mm = 2.5;
}

static void mk_heel_ulcer(sim_scene *sc)
{
    sc->surface.kind = SIM_SURFACE_HEEL;
    sc->surface.across_mm = 30.0;
    sc->surface.along_mm = 45.0;
    sc->margin.kind = SIM_MARGIN_IRREGULAR;
    sc->margin.a_mm = 12.0;
    sc->margin.b_mm = 10.0;
    sc->margin.angle_deg = 20.0;
    sc->margin.harmonics = 6;
    sc->margin.irregularity = 0.10;
    sc->profile.kind = SIM_PROFILE_CRATER;
    sc->profile.depth_mm = 4.0;
    sc->profile.floor = 0.4;
    sc->profile.granulation_mm = 0.3;
    sc->profile.granulation_cell_mm = 2.0;
}

static void mk_shallow_abrasion(sim_scene *sc)
{
    sc->margin.kind = SIM_MARGIN_IRREGULAR;
    sc->margin.a_mm = 20.0;
    sc->margin.b_mm = 13.0;
    sc->margin.angle_deg = 30.0;
    sc->margin.harmonics = 10;
    sc->margin.irregularity = 0.15;
    sc->profile.kind = SIM_PROFILE_CRATER;
    sc->profile.depth_mm = 0.5;
    sc->profile.floor = 0.6;
}

static void mk_deep_crater(sim_scene *sc)
{
    sc->margin.kind = SIM_MARGIN_IRREGULAR;
    sc->margin.a_mm = 20.0;
    sc->margin.b_mm = 16.0;
    sc->margin.angle_deg = -15.0;
    sc->margin.harmonics = 5;
    sc->margin.irregularity = 0.08;
    sc->profile.kind = SIM_PROFILE_CRATER;
    sc->profile.depth_mm = 15.0;
    sc->profile.floor = 0.5;
}

static void mk_granulating(sim_scene *sc)
{
    sc->margin.kind = SIM_MARGIN_ELLIPSE;
    sc->margin.a_mm = 14.0;
    sc->margin.b_mm = 10.0;
    sc->margin.angle_deg = 10.0;
    sc->profile.kind = SIM_PROFILE_CRATER;
    sc->profile.depth_mm = 1.0;
    sc->profile.floor = 0.5;
    sc->profile.granulation_mm = 1.4;
    sc->profile.granulation_cell_mm = 2.5;
}

static void mk_bowl_limb(sim_scene *sc)
{
    sc->surface.kind = SIM_SURFACE_CYLINDER;
    sc->surface.radius_mm = 45.0;
    sc->margin.kind = SIM_MARGIN_ELLIPSE;
    sc->margin.a_mm = 12.0;
    sc->margin.b_mm = 9.0;
    sc->margin.angle_deg = 90.0;
    sc->profile.kind = SIM_PROFILE_BOWL;
    sc->profile.depth_mm = 5.0;
}

static const builtin g_builtins[] = {
    {"plane", "plane skin, no wound (flatness and decoding checks)", mk_plane},
    {"bowl-plane", "half-ellipsoid cavity 30x20 mm, 6 mm deep, in a plane (closed-form truth)",
     mk_bowl_plane},
    {"limb-ulcer", "irregular sloping ulcer 36x24 mm, 3 mm deep, granulation, on a 50 mm limb",
     mk_limb_ulcer},
    {"heel-ulcer", "irregular crater 24x20 mm, 4 mm deep, on a doubly curved heel (30/45 mm)",
     mk_heel_ulcer},
    {"shallow-abrasion", "irregular abrasion 40x26 mm, 0.5 mm deep, in a plane",
     mk_shallow_abrasion},
    {"deep-crater", "irregular flat-bottomed crater 40x32 mm, 15 mm deep, in a plane",
     mk_deep_crater},
    {"granulating", "elliptic 1 mm deep wound with raised hypergranulation, in a plane",
     mk_granulating},
    {"bowl-limb", "half-ellipsoid cavity 24x18 mm, 5 mm deep, on a 45 mm limb (closed-form truth)",
     mk_bowl_limb},
};
#define NBUILTIN ((int)(sizeof g_builtins / sizeof g_builtins[0]))

int sim_scene_builtin_count(void)
{
    return NBUILTIN;
}

const char *sim_scene_builtin_name(int i)
{
    return i >= 0 && i < NBUILTIN ? g_builtins[i].name : NULL;
}

const char *sim_scene_builtin_summary(int i)
{
    return i >= 0 && i < NBUILTIN ? g_builtins[i].summary : NULL;
}

int sim_scene_builtin(const char *name, sim_scene *sc)
{
    for (int i = 0; i < NBUILTIN; i++) {
        if (strcmp(name, g_builtins[i].name) == 0) {
            sim_scene_default(sc);
            snprintf(sc->name, sizeof sc->name, "%s", g_builtins[i].name);
            g_builtins[i].make(sc);
            return 0;
        }
    }
    return -1;
}

/* ---- names ------------------------------------------------------------------------ */

static const char *const g_surface_names[] = {"plane", "cylinder", "heel"};
static const char *const g_margin_names[] = {"none", "ellipse", "irregular"};
static const char *const g_profile_names[] = {"bowl", "crater", "slope"};

const char *sim_surface_name(sim_surface_kind k)
{
    return (unsigned)k < 3u ? g_surface_names[k] : "?";
}
const char *sim_margin_name(sim_margin_kind k)
{
    return (unsigned)k < 3u ? g_margin_names[k] : "?";
}
const char *sim_profile_name(sim_profile_kind k)
{
    return (unsigned)k < 3u ? g_profile_names[k] : "?";
}

static int parse_name(const char *s, const char *const *names, int n)
{
    for (int i = 0; i < n; i++) {
        if (strcmp(s, names[i]) == 0) {
            return i;
        }
    }
    return -1;
}
int sim_surface_parse(const char *s)
{
    return parse_name(s, g_surface_names, 3);
}
int sim_margin_parse(const char *s)
{
    return parse_name(s, g_margin_names, 3);
}
int sim_profile_parse(const char *s)
{
    return parse_name(s, g_profile_names, 3);
}

/* ---- pose ---------------------------------------------------------------------------- */

static void matmul3(const double A[9], const double B[9], double C[9])
{
    double T[9];
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            T[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
        }
    }
    memcpy(C, T, sizeof T);
}

static void pose_matrix(const sim_pose *p, double R[9], double T[3])
{
    /* nominal: e1 = +x, e2 = -y (image up), e3 = -z (towards the camera) */
    const double R0[9] = {1, 0, 0, 0, -1, 0, 0, 0, -1};
    double cr = cos(p->roll_deg * DEG), sr = sin(p->roll_deg * DEG);
    const double Rroll[9] = {cr, -sr, 0, sr, cr, 0, 0, 0, 1}; /* in the skin plane */
    double cx = cos(p->tilt_x_deg * DEG), sx = sin(p->tilt_x_deg * DEG);
    const double Rx[9] = {1, 0, 0, 0, cx, -sx, 0, sx, cx};
    double cy = cos(p->tilt_y_deg * DEG), sy = sin(p->tilt_y_deg * DEG);
    const double Ry[9] = {cy, 0, sy, 0, 1, 0, -sy, 0, cy};
    double M[9];
    matmul3(R0, Rroll, M);
    matmul3(Rx, M, M);
    matmul3(Ry, M, R);
    T[0] = p->offset_mm[0];
    T[1] = p->offset_mm[1];
    T[2] = p->distance_mm;
}

void sim_skin_to_camera(const sim_scene *sc, const double Xs[3], double Xc[3])
{
    const double *R = sc->d.R;
    double o[3];
    for (int i = 0; i < 3; i++) {
        o[i] = R[3 * i] * Xs[0] + R[3 * i + 1] * Xs[1] + R[3 * i + 2] * Xs[2] + sc->d.T[i];
    }
    memcpy(Xc, o, sizeof o);
}

void sim_camera_to_skin(const sim_scene *sc, const double Xc[3], double Xs[3])
{
    const double *R = sc->d.R;
    double d[3] = {Xc[0] - sc->d.T[0], Xc[1] - sc->d.T[1], Xc[2] - sc->d.T[2]};
    double o[3];
    for (int i = 0; i < 3; i++) {
        o[i] = R[i] * d[0] + R[3 + i] * d[1] + R[6 + i] * d[2];
    }
    memcpy(Xs, o, sizeof o);
}

void sim_skin_dir_to_camera(const sim_scene *sc, const double ds[3], double dc[3])
{
    const double *R = sc->d.R;
    double o[3];
    for (int i = 0; i < 3; i++) {
        o[i] = R[3 * i] * ds[0] + R[3 * i + 1] * ds[1] + R[3 * i + 2] * ds[2];
    }
    memcpy(dc, o, sizeof o);
}

void sim_camera_dir_to_skin(const sim_scene *sc, const double dc[3], double ds[3])
{
    const double *R = sc->d.R;
    double o[3];
    for (int i = 0; i < 3; i++) {
        o[i] = R[i] * dc[0] + R[3 + i] * dc[1] + R[6 + i] * dc[2];
    }
    memcpy(ds, o, sizeof o);
}

/* ---- lid and normal-offset coordinates ------------------------------------------------ */

void sim_lid_eval(const sim_scene *sc, double s, double t, sim_lid *L)
{
    memset(L, 0, sizeof *L);
    switch (sc->surface.kind) {
    case SIM_SURFACE_PLANE:
        L->P[0] = s;
        L->P[1] = t;
        L->Ps[0] = 1;
        L->Pt[1] = 1;
        L->N[2] = 1;
        L->J = 1;
        break;
    case SIM_SURFACE_CYLINDER: {
        double R = sc->surface.radius_mm, th = s / R, c = cos(th), sn = sin(th);
        L->P[0] = R * sn;
        L->P[1] = t;
        L->P[2] = R * c - R;
        L->Ps[0] = c;
        L->Ps[2] = -sn;
        L->Pt[1] = 1;
        L->N[0] = sn;
        L->N[2] = c;
        L->Ns[0] = c / R;
        L->Ns[2] = -sn / R;
        L->J = 1;
        L->H = 0.5 / R;
        break;
    }
    case SIM_SURFACE_HEEL: {
        double r = sc->surface.across_mm, c = sc->surface.along_mm, Rm = c - r;
        double psi = s / r, phi = t / c;
        double cp = cos(psi), sp = sin(psi), cf = cos(phi), sf = sin(phi);
        double q = Rm + r * cp;
        L->P[0] = r * sp;
        L->P[1] = q * sf;
        L->P[2] = q * cf - c;
        L->Ps[0] = cp;
        L->Ps[1] = -sp * sf;
        L->Ps[2] = -sp * cf;
        L->Pt[1] = q * cf / c;
        L->Pt[2] = -q * sf / c;
        L->N[0] = sp;
        L->N[1] = cp * sf;
        L->N[2] = cp * cf;
        L->Ns[0] = cp / r;
        L->Ns[1] = -sp * sf / r;
        L->Ns[2] = -sp * cf / r;
        L->Nt[1] = cp * cf / c;
        L->Nt[2] = -cp * sf / c;
        L->J = q / c;
        double k1 = 1.0 / r, k2 = cp / q;
        L->H = 0.5 * (k1 + k2);
        L->K = k1 * k2;
        break;
    }
    }
}

bool sim_local(const sim_scene *sc, const double X[3], double *s, double *t, double *h,
               double grad[9])
{
    switch (sc->surface.kind) {
    case SIM_SURFACE_PLANE:
        *s = X[0];
        *t = X[1];
        *h = -X[2];
        if (grad != NULL) {
            const double g[9] = {1, 0, 0, 0, 1, 0, 0, 0, -1};
            memcpy(grad, g, sizeof g);
        }
        return true;
    case SIM_SURFACE_CYLINDER: {
        double R = sc->surface.radius_mm;
        double a = X[0], b = X[2] + R;
        double r2 = a * a + b * b;
        if (!(r2 > 1e-18)) {
            return false;
        }
        double r = sqrt(r2);
        *s = R * atan2(a, b);
        *t = X[1];
        *h = R - r;
        if (grad != NULL) {
            grad[0] = R * b / r2;
            grad[1] = 0;
            grad[2] = -R * a / r2;
            grad[3] = 0;
            grad[4] = 1;
            grad[5] = 0;
            grad[6] = -a / r;
            grad[7] = 0;
            grad[8] = -b / r;
        }
        return true;
    }
    case SIM_SURFACE_HEEL: {
        double r = sc->surface.across_mm, c = sc->surface.along_mm, Rm = c - r;
        double y = X[1], w = X[2] + c;
        double q2 = y * y + w * w;
        if (!(q2 > 1e-18)) {
            return false;
        }
        double q = sqrt(q2);
        double a = q - Rm, b = X[0];
        double p2 = a * a + b * b;
        if (!(p2 > 1e-18)) {
            return false;
        }
        double p = sqrt(p2);
        *s = r * atan2(b, a);
        *t = c * atan2(y, w);
        *h = r - p;
        if (grad != NULL) {
            /* grad q = (0, y, w)/q; grad phi = (0, w, -y)/q^2; grad a = grad q; grad b = e1 */
            double gq[3] = {0, y / q, w / q};
            /* grad psi = (a grad b - b grad a) / p^2 */
            grad[0] = r * (a * 1.0 - b * gq[0]) / p2;
            grad[1] = r * (-b * gq[1]) / p2;
            grad[2] = r * (-b * gq[2]) / p2;
            grad[3] = 0;
            grad[4] = c * w / q2;
            grad[5] = -c * y / q2;
            /* grad h = -(a grad a + b grad b)/p */
            grad[6] = -(b * 1.0 + a * gq[0]) / p;
            grad[7] = -(a * gq[1]) / p;
            grad[8] = -(a * gq[2]) / p;
        }
        return true;
    }
    }
    return false;
}

double sim_param_speed(const sim_scene *sc, double h_lo, double h_hi, double s_ext)
{
    (void)h_lo;
    switch (sc->surface.kind) {
    case SIM_SURFACE_PLANE:
        return 1.0;
    case SIM_SURFACE_CYLINDER: {
        double R = sc->surface.radius_mm;
        double v = R / (R - h_hi);
        return v > 1.0 ? v : 1.0;
    }
    case SIM_SURFACE_HEEL: {
        double r = sc->surface.across_mm, c = sc->surface.along_mm, Rm = c - r;
        double rho = r - h_hi;
        double psi = s_ext / r;
        if (psi > 1.4) {
            psi = 1.4;
        }
        double q = Rm + rho * cos(psi);
        double v1 = r / rho, v2 = c / q;
        double v = v1 > v2 ? v1 : v2;
        return v > 1.0 ? v : 1.0;
    }
    }
    return 1.0;
}

/* ---- margin and depth ----------------------------------------------------------------- */

/* the margin radius from cos phi, sin phi (no trigonometric calls: the depth function
 * runs tens of millions of times per render) */
static void ellipse_radius(const sim_scene *sc, double cp, double sp, double *r, double *dr)
{
    double A = sc->margin.a_mm, B = sc->margin.b_mm;
    /* cos/sin of phi - alpha */
    double c = cp * sc->d.ca + sp * sc->d.sa;
    double s = sp * sc->d.ca - cp * sc->d.sa;
    double Q = B * B * c * c + A * A * s * s;
    double sq = sqrt(Q);
    *r = A * B / sq;
    *dr = -A * B * (A * A - B * B) * s * c / (Q * sq);
}

static void margin_radius_cs(const sim_scene *sc, double c1, double s1, double *r, double *dr)
{
    double re, dre;
    ellipse_radius(sc, c1, s1, &re, &dre);
    if (sc->margin.kind != SIM_MARGIN_IRREGULAR) {
        *r = re;
        *dr = dre;
        return;
    }
    /* exp of a Fourier series; the harmonics by angle addition (k = 0 and 1 are zero
     * but for an explicit shape) */
    double ck = c1, sk = s1; /* cos kphi, sin kphi at k = 1 */
    double L = sc->d.fa[0] + sc->d.fa[1] * c1 + sc->d.fb[1] * s1;
    double dL = -sc->d.fa[1] * s1 + sc->d.fb[1] * c1;
    int kmax = sc->margin.shape_n > 0 ? sc->margin.shape_n : sc->margin.harmonics;
    for (int k = 2; k <= kmax; k++) {
        double cn = ck * c1 - sk * s1, sn = sk * c1 + ck * s1;
        ck = cn;
        sk = sn;
        L += sc->d.fa[k] * ck + sc->d.fb[k] * sk;
        dL += k * (-sc->d.fa[k] * sk + sc->d.fb[k] * ck);
    }
    double e = exp(L);
    *r = re * e;
    *dr = dre * e + re * e * dL;
}

void sim_margin_radius(const sim_scene *sc, double phi, double *r, double *dr)
{
    margin_radius_cs(sc, cos(phi), sin(phi), r, dr);
}

/* granulation: compact C3 bumps a (1 - d^2/Rb^2)^4 on a jittered lattice */
static double granulation(const sim_scene *sc, double s, double t, double g[2])
{
    double cell = sc->profile.granulation_cell_mm, A = sc->profile.granulation_mm;
    int64_t i0 = (int64_t)floor(s / cell), j0 = (int64_t)floor(t / cell);
    double v = 0, gs = 0, gt = 0;
    for (int64_t j = j0 - 1; j <= j0 + 1; j++) {
        for (int64_t i = i0 - 1; i <= i0 + 1; i++) {
            uint64_t hsh = sim_hash3(sc->d.gran_seed, i, j);
            double u1 = (double)(hsh & 0xffff) / 65535.0;
            double u2 = (double)((hsh >> 16) & 0xffff) / 65535.0;
            double u3 = (double)((hsh >> 32) & 0xffff) / 65535.0;
            double u4 = (double)((hsh >> 48) & 0xffff) / 65535.0;
            double cs = ((double)i + 0.15 + 0.7 * u1) * cell;
            double ct = ((double)j + 0.15 + 0.7 * u2) * cell;
            double amp = A * (0.5 + 0.5 * u3);
            double Rb = cell * (0.8 + 0.3 * u4);
            double ds = s - cs, dt = t - ct;
            double q = (ds * ds + dt * dt) / (Rb * Rb);
            if (q >= 1.0) {
                continue;
            }
            double w = 1.0 - q, w3 = w * w * w;
            v += amp * w3 * w;
            double f = -8.0 * amp * w3 / (Rb * Rb);
            gs += f * ds;
            gt += f * dt;
        }
    }
    if (g != NULL) {
        g[0] = gs;
        g[1] = gt;
    }
    return v;
}

double sim_depth(const sim_scene *sc, double s, double t, double grad[2], double *rho_out)
{
    if (grad != NULL) {
        grad[0] = grad[1] = 0;
    }
    if (sc->margin.kind == SIM_MARGIN_NONE) {
        if (rho_out != NULL) {
            *rho_out = INFINITY;
        }
        return 0;
    }
    double r2 = s * s + t * t;
    double rmax = sc->d.r_max;
    if (r2 >= rmax * rmax) {
        if (rho_out != NULL) {
            *rho_out = sqrt(r2) / sc->d.r_min;
        }
        return 0;
    }
    double r = sqrt(r2);
    double rho, grho[2] = {0, 0};
    if (r < 1e-12) {
        rho = 0;
    } else {
        double rm, drm;
        margin_radius_cs(sc, s / r, t / r, &rm, &drm);
        rho = r / rm;
        /* grad rho = grad r / rm - r drm / rm^2 grad phi */
        double gr[2] = {s / r, t / r}, gp[2] = {-t / r2, s / r2};
        grho[0] = gr[0] / rm - r * drm / (rm * rm) * gp[0];
        grho[1] = gr[1] / rm - r * drm / (rm * rm) * gp[1];
    }
    if (rho_out != NULL) {
        *rho_out = rho;
    }
    return sim_depth_rho(sc, s, t, rho, grho, grad);
}

double sim_depth_rho(const sim_scene *sc, double s, double t, double rho, const double grho[2],
                     double grad[2])
{
    if (grad != NULL) {
        grad[0] = grad[1] = 0;
    }
    if (rho >= 1.0 || sc->margin.kind == SIM_MARGIN_NONE) {
        return 0;
    }
    double rmax = sc->d.r_max;
    const sim_profile *pf = &sc->profile;
    double C = pf->depth_mm, p, dp; /* profile and d profile / d rho */
    double gx[2] = {0, 0};         /* extra gradient (slope factor) */
    switch (pf->kind) {
    case SIM_PROFILE_CRATER: {
        double f = pf->floor;
        if (rho <= f) {
            p = C;
            dp = 0;
        } else {
            double x = (rho - f) / (1.0 - f), q = sqrt((1.0 - x) * (1.0 + x));
            p = C * q;
            dp = -C * x / q / (1.0 - f);
        }
        break;
    }
    case SIM_PROFILE_SLOPE: {
        double q = sqrt((1.0 - rho) * (1.0 + rho));
        double g = pf->slope, nrm = 1.0 + fabs(g);
        double xi = (s * sc->d.slope_c + t * sc->d.slope_s) / rmax;
        double m = (1.0 + g * xi) / nrm;
        double pb = C * q;
        p = pb * m;
        dp = -C * rho / q * m;
        gx[0] = pb * g / nrm * sc->d.slope_c / rmax;
        gx[1] = pb * g / nrm * sc->d.slope_s / rmax;
        break;
    }
    case SIM_PROFILE_BOWL:
    default: {
        double q = sqrt((1.0 - rho) * (1.0 + rho));
        p = C * q;
        dp = -C * rho / q;
        break;
    }
    }
    double D = p;
    double gD[2] = {dp * grho[0] + gx[0], dp * grho[1] + gx[1]};
    if (pf->granulation_mm > 0) {
        double om = 1.0 - rho * rho, w = om * om, dw = -4.0 * rho * om;
        double gg[2];
        double G = granulation(sc, s, t, gg);
        D -= w * G;
        gD[0] -= dw * grho[0] * G + w * gg[0];
        gD[1] -= dw * grho[1] * G + w * gg[1];
    }
    if (grad != NULL) {
        grad[0] = gD[0];
        grad[1] = gD[1];
    }
    return D;
}

/* ---- validation and preparation --------------------------------------------------------- */

static bool in_range(double v, double lo, double hi)
{
    return isfinite(v) && v >= lo && v <= hi;
}

#define CHECK(cond, ...) do { if (!(cond)) { return fail(err, errlen, __VA_ARGS__); } } while (0)

static int check_lens(const pde_lens *L, const char *who, char *err, size_t errlen)
{
    CHECK(L->width >= 1 && L->width <= 16384 && L->height >= 1 && L->height <= 16384,
          "calibration.%s: width and height must be integers 1 to 16384", who);
    CHECK(isfinite(L->fx) && L->fx > 0, "calibration.%s.fx: must be finite and > 0", who);
    CHECK(isfinite(L->fy) && L->fy > 0, "calibration.%s.fy: must be finite and > 0", who);
    CHECK(isfinite(L->cx) && isfinite(L->cy), "calibration.%s.cx, cy: must be finite", who);
    for (int i = 0; i < 5; i++) {
        CHECK(isfinite(L->dist[i]) && fabs(L->dist[i]) < 10,
              "calibration.%s.dist: five finite numbers of magnitude < 10", who);
    }
    return 0;
}

int sim_scene_prepare(sim_scene *sc, char *err, size_t errlen)
{
    sc->d.prepared = false;
    const sim_surface *su = &sc->surface;
    const sim_margin *m = &sc->margin;
    const sim_profile *pf = &sc->profile;
    const sim_pose *po = &sc->pose;

    CHECK((unsigned)su->kind < 3u, "surface.kind: must be plane, cylinder or heel");
    if (su->kind == SIM_SURFACE_CYLINDER) {
        CHECK(in_range(su->radius_mm, 20, 200), "surface.radius_mm: must be in [20, 200] (limbs: 40-60)");
    }
    if (su->kind == SIM_SURFACE_HEEL) {
        CHECK(in_range(su->across_mm, 15, 100), "surface.across_mm: must be in [15, 100]");
        CHECK(in_range(su->along_mm, su->across_mm, 300),
              "surface.along_mm: must be in [across_mm, 300]");
    }
    CHECK((unsigned)m->kind < 3u, "margin.kind: must be none, ellipse or irregular");
    if (m->kind != SIM_MARGIN_NONE) {
        CHECK(in_range(m->a_mm, 1, 60), "margin.a_mm: must be in [1, 60]");
        CHECK(in_range(m->b_mm, 1, 60), "margin.b_mm: must be in [1, 60]");
        CHECK(in_range(m->angle_deg, -360, 360), "margin.angle_deg: must be in [-360, 360]");
        CHECK(m->shape_n >= 0 && m->shape_n <= SIM_MAX_HARMONICS,
              "margin.shape: 0 to %d harmonics", SIM_MAX_HARMONICS);
        CHECK(m->shape_n == 0 || m->kind == SIM_MARGIN_IRREGULAR,
              "margin.shape_cos/shape_sin: only for an irregular margin");
        for (int k = 0; k <= m->shape_n && m->shape_n > 0; k++) {
            CHECK(in_range(m->shape_cos[k], -2, 2) && in_range(m->shape_sin[k], -2, 2),
                  "margin.shape_cos/shape_sin: each coefficient in [-2, 2]");
        }
        if (m->kind == SIM_MARGIN_IRREGULAR && m->shape_n == 0) {
            CHECK(m->harmonics >= 2 && m->harmonics <= SIM_MAX_HARMONICS,
                  "margin.harmonics: must be an integer 2 to %d", SIM_MAX_HARMONICS);
            CHECK(in_range(m->irregularity, 0, 0.4), "margin.irregularity: must be in [0, 0.4]");
        }
        CHECK((unsigned)pf->kind < 3u, "profile.kind: must be bowl, crater or slope");
        CHECK(in_range(pf->depth_mm, 0.05, 40), "profile.depth_mm: must be in [0.05, 40]");
        CHECK(in_range(pf->floor, 0, 0.95), "profile.floor: must be in [0, 0.95]");
        CHECK(in_range(pf->slope, -0.95, 0.95), "profile.slope: must be in [-0.95, 0.95]");
        CHECK(in_range(pf->slope_angle_deg, -360, 360), "profile.slope_angle_deg: must be in [-360, 360]");
        CHECK(in_range(pf->granulation_mm, 0, 5), "profile.granulation_mm: must be in [0, 5]");
        CHECK(in_range(pf->granulation_cell_mm, 0.5, 10),
              "profile.granulation_cell_mm: must be in [0.5, 10]");
    }
    CHECK(in_range(po->distance_mm, 60, 400), "pose.distance_mm: must be in [60, 400]");
    CHECK(in_range(po->offset_mm[0], -100, 100) && in_range(po->offset_mm[1], -100, 100),
          "pose.offset_mm: each must be in [-100, 100]");
    CHECK(in_range(po->tilt_x_deg, -70, 70), "pose.tilt_x_deg: must be in [-70, 70]");
    CHECK(in_range(po->tilt_y_deg, -70, 70), "pose.tilt_y_deg: must be in [-70, 70]");
    CHECK(in_range(po->roll_deg, -360, 360), "pose.roll_deg: must be in [-360, 360]");
    CHECK(sc->sensor.bit_depth >= 8 && sc->sensor.bit_depth <= 16, "sensor.bit_depth: must be an integer 8 to 16");
    CHECK(sc->sensor.black_level >= 0 && sc->sensor.black_level < (1 << sc->sensor.bit_depth),
          "sensor.black_level: must be an integer, 0 <= black_level < 2^bit_depth");
    int e = check_lens(&sc->rig.camera, "camera", err, errlen);
    if (e) {
        return e;
    }
    e = check_lens(&sc->rig.projector, "projector", err, errlen);
    if (e) {
        return e;
    }
    CHECK(pde_rig_check(&sc->rig) == 0,
          "calibration.projector_from_camera: R must be a rotation and t not all zero");

    /* derived */
    sc->d.ca = cos(m->angle_deg * DEG);
    sc->d.sa = sin(m->angle_deg * DEG);
    sc->d.slope_c = cos(pf->slope_angle_deg * DEG);
    sc->d.slope_s = sin(pf->slope_angle_deg * DEG);
    sc->d.gran_seed = sim_rng_derive(sc->seed, 101);
    sc->d.tex_seed = sim_rng_derive(sc->seed, 102);
    memset(sc->d.fa, 0, sizeof sc->d.fa);
    memset(sc->d.fb, 0, sizeof sc->d.fb);
    if (m->kind == SIM_MARGIN_IRREGULAR && m->shape_n > 0) {
        for (int k = 0; k <= m->shape_n; k++) {
            sc->d.fa[k] = m->shape_cos[k];
            sc->d.fb[k] = m->shape_sin[k];
        }
    } else if (m->kind == SIM_MARGIN_IRREGULAR) {
        sim_rng rng;
        sim_rng_seed(&rng, sim_rng_derive(sc->seed, 100));
        double ss = 0;
        for (int k = 2; k <= m->harmonics; k++) {
            sc->d.fa[k] = sim_rng_normal(&rng) / k;
            sc->d.fb[k] = sim_rng_normal(&rng) / k;
            ss += 0.5 * (sc->d.fa[k] * sc->d.fa[k] + sc->d.fb[k] * sc->d.fb[k]);
        }
        double scale = ss > 0 ? m->irregularity / sqrt(ss) : 0;
        for (int k = 2; k <= m->harmonics; k++) {
            sc->d.fa[k] *= scale;
            sc->d.fb[k] *= scale;
        }
    }
    pose_matrix(po, sc->d.R, sc->d.T);
    sc->d.r_max = sc->d.r_min = 0;
    sc->d.d_max = sc->d.d_min = 0;
    if (m->kind != SIM_MARGIN_NONE) {
        double rmax = 0, rmin = INFINITY;
        sc->d.r_max = 1e9; /* sim_margin_radius does not read it */
        for (int i = 0; i < 8192; i++) {
            double r, dr;
            sim_margin_radius(sc, 2.0 * M_PI * i / 8192.0, &r, &dr);
            rmax = r > rmax ? r : rmax;
            rmin = r < rmin ? r : rmin;
        }
        /* samples of a smooth curve with <= 16 harmonics: a 0.1% bound is safe */
        sc->d.r_max = rmax * 1.001 + 1e-3;
        sc->d.r_min = rmin * 0.999;
        sc->d.d_max = pf->depth_mm;
        if (pf->granulation_mm > 0) {
            double step = pf->granulation_cell_mm / 16.0;
            if (step > 0.1) {
                step = 0.1;
            }
            int n = (int)ceil(sc->d.r_max / step);
            double dmin = 0;
            for (int j = -n; j <= n; j++) {
                for (int i = -n; i <= n; i++) {
                    double D = sim_depth(sc, i * step, j * step, NULL, NULL);
                    dmin = D < dmin ? D : dmin;
                }
            }
            /* bumps curve by at most 8A/Rb^2: the sampled minimum is within
             * 8A/Rb^2 * step^2 / 4 of the true one */
            double Rb = 0.8 * pf->granulation_cell_mm;
            double slack = 2.0 * pf->granulation_mm * step * step / (Rb * Rb) + 0.005;
            sc->d.d_min = dmin < 0 ? dmin - slack : 0;
        }
        /* the wound must sit on the front of the surface, and the depth must stay below
         * the radius of curvature (so that the normal offset does not fold) */
        if (su->kind == SIM_SURFACE_CYLINDER) {
            CHECK(sc->d.r_max < 0.45 * M_PI * su->radius_mm,
                  "margin: the wound (%.1f mm radius) does not fit on the front of a %.1f mm limb",
                  sc->d.r_max, su->radius_mm);
            CHECK(pf->depth_mm < 0.6 * su->radius_mm,
                  "profile.depth_mm: must be below 0.6 x the limb radius");
        } else if (su->kind == SIM_SURFACE_HEEL) {
            CHECK(sc->d.r_max < 1.2 * su->across_mm,
                  "margin: the wound (%.1f mm radius) does not fit on a heel of %.1f mm",
                  sc->d.r_max, su->across_mm);
            CHECK(pf->depth_mm < 0.6 * su->across_mm,
                  "profile.depth_mm: must be below 0.6 x surface.across_mm");
        }
    }
    /* the camera must be outside the skin, above anything raised */
    double O[3] = {0, 0, 0}, Os[3], s, t, h;
    sim_camera_to_skin(sc, O, Os);
    bool ok = sim_local(sc, Os, &s, &t, &h, NULL);
    CHECK(ok && h < sc->d.d_min - 5.0, "pose: the camera is inside or too close to the skin");
    sc->d.prepared = true;
    return 0;
}

/* The poses of the validation suite (sim/scene.h). */
void sim_suite_pose(char pose, sim_scene *sc)
{
    if (pose == 'b') {
        sc->pose.distance_mm = 140;
        sc->pose.tilt_x_deg = 15;
        sc->pose.tilt_y_deg = -12;
        sc->pose.roll_deg = 25;
        sc->pose.offset_mm[0] = 4;
        sc->pose.offset_mm[1] = -3;
    }
}

void sim_scene_scale_camera(sim_scene *sc, double f)
{
    pde_lens *c = &sc->rig.camera;
    int w = (int)floor(c->width * f + 0.5), h = (int)floor(c->height * f + 0.5);
    c->fx *= f;
    c->fy *= f;
    c->cx = (c->cx + 0.5) * f - 0.5;
    c->cy = (c->cy + 0.5) * f - 0.5;
    c->width = w < 1 ? 1 : w;
    c->height = h < 1 ? 1 : h;
}
