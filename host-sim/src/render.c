/*
 * The renderer: per-pose geometry per pixel, then cheap frames from blurred pattern
 * tables and a sensor model (see sim/render.h).
 */
#include "sim/util.h"
#include "sim/render.h"
#include "sim/rng.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "pdecore/camera.h"

#define SIGMA_STEP 0.25       /* table spacing in sigma, projector px */
#define SIGMA_BINS 65         /* sigma up to 16 px */
#define SIGMA_MAX (SIGMA_STEP * (SIGMA_BINS - 1))
#define TAB_RES 8             /* table samples per projector px */
#define TAB_PAD 100           /* projector px of margin on each side (> 6 sigma max) */
#define Z_REF 150.0           /* mm: irradiance 1 facing the projector at this depth */

#define fail sim_fail

/* CPU time of this thread: the stage timings mean "on one core" even on a busy host */
static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int sim_optics_level(int level, sim_optics *o)
{
    memset(o, 0, sizeof *o);
    if (level < 0 || level > SIM_LEVEL_REAL) {
        return -1;
    }
    o->level = level;
    o->skin_albedo = 0.55;
    o->bed_albedo = 0.30;
    o->gamma = 1.0;
    o->exposure = 0.9;
    o->shininess = 40.0;
    o->point_sample = level == 0;
    if (level >= 1) {
        o->read_noise_dn = 2.0;
        o->e_per_dn = 8.0;
        o->ambient = 0.03;
        o->defocus_px = 0.7;
    }
    if (level >= 2) {
        o->subsurface_mm = 0.3;
        o->specular = 0.5;
        o->texture = true;
    }
    if (level == 3) {
        o->tremor_mm = 0.3;
        o->tremor_deg = 0.1;
        o->gamma = 1.1;
    }
    if (level == SIM_LEVEL_REAL) {
        o->ambient = 0.05;
        o->background = 2.0;
        o->background_albedo = 0.5;
        o->focus_mm = 150.0;
        o->defocus_gain_px = 6.0;
        o->camera_defocus_gain_px = 3.0;
        o->specular = 1.5;
        o->shininess = 60.0;
        o->gamma = 1.15;
        o->interreflect = 1.0;
        o->tremor_rms_mm = 0.2;
        o->drift_mm_s = 1.0;
    }
    return 0;
}

int sim_level_parse(const char *s)
{
    if (strcmp(s, "real") == 0) {
        return SIM_LEVEL_REAL;
    }
    if (s[0] >= '0' && s[0] <= '0' + SIM_LEVEL_REAL && s[1] == '\0') {
        return s[0] - '0';
    }
    return -1;
}

/* ---- hand motion per unit time -------------------------------------------------------------- */

void sim_hand_init(sim_hand *h, uint64_t seed, double rms_mm, double drift_mm_s)
{
    sim_rng r;
    sim_rng_seed(&r, seed);
    memset(h, 0, sizeof *h);
    for (int a = 0; a < 3; a++) {
        double ss = 0;
        for (int k = 0; k < 3; k++) {
            h->freq[a][k] = 8.0 + 4.0 * sim_rng_uniform(&r);
            h->phase[a][k] = 2.0 * M_PI * sim_rng_uniform(&r);
            h->amp[a][k] = 0.5 + sim_rng_uniform(&r);
            ss += 0.5 * h->amp[a][k] * h->amp[a][k];
        }
        double scale = rms_mm / sqrt(3.0) / sqrt(ss);
        for (int k = 0; k < 3; k++) {
            h->amp[a][k] *= scale;
        }
    }
    /* a uniform direction on the sphere */
    double zc = 2.0 * sim_rng_uniform(&r) - 1.0, ph = 2.0 * M_PI * sim_rng_uniform(&r);
    double rr = sqrt(fmax(0.0, 1.0 - zc * zc));
    h->dir[0] = rr * cos(ph);
    h->dir[1] = rr * sin(ph);
    h->dir[2] = zc;
    h->drift_mm_s = drift_mm_s;
}

void sim_hand_at(const sim_hand *h, double t, double v[3])
{
    for (int a = 0; a < 3; a++) {
        double x = h->drift_mm_s * h->dir[a] * t;
        for (int k = 0; k < 3; k++) {
            x += h->amp[a][k] * sin(2.0 * M_PI * h->freq[a][k] * t + h->phase[a][k]);
        }
        v[a] = x;
    }
}

void sim_hand_mean(const sim_hand *h, double t0, double period, int n, double mean[3])
{
    mean[0] = mean[1] = mean[2] = 0;
    for (int k = 0; k < n; k++) {
        double v[3];
        sim_hand_at(h, t0 + k * period, v);
        for (int a = 0; a < 3; a++) {
            mean[a] += v[a] / n;
        }
    }
}

void sim_hand_apply(const sim_hand *h, double t, const double mean[3], sim_rigid *m)
{
    double v[3];
    sim_hand_at(h, t, v);
    for (int a = 0; a < 3; a++) {
        m->t[a] += v[a] - mean[a];
    }
}

/* ---- rigid motion --------------------------------------------------------------------------- */

void sim_rigid_identity(sim_rigid *m)
{
    memset(m, 0, sizeof *m);
    m->R[0] = m->R[4] = m->R[8] = 1.0;
}

void sim_rigid_from6(const double v[6], sim_rigid *m)
{
    double wx = v[3], wy = v[4], wz = v[5];
    double th = sqrt(wx * wx + wy * wy + wz * wz);
    sim_rigid_identity(m);
    m->t[0] = v[0];
    m->t[1] = v[1];
    m->t[2] = v[2];
    if (th < 1e-15) {
        return;
    }
    double kx = wx / th, ky = wy / th, kz = wz / th, c = cos(th), s = sin(th), C = 1.0 - c;
    double R[9] = {c + kx * kx * C,      kx * ky * C - kz * s, kx * kz * C + ky * s,
                   ky * kx * C + kz * s, c + ky * ky * C,      ky * kz * C - kx * s,
                   kz * kx * C - ky * s, kz * ky * C + kx * s, c + kz * kz * C};
    memcpy(m->R, R, sizeof R);
}

void sim_motion_init(sim_motion *m, uint64_t seed, double tremor_mm, double tremor_deg)
{
    sim_rng r;
    sim_rng_seed(&r, seed);
    for (int a = 0; a < 6; a++) {
        double ss = 0;
        for (int k = 0; k < 4; k++) {
            m->freq[a][k] = k < 3 ? 6.0 + 6.0 * sim_rng_uniform(&r) : 0.5 + 1.5 * sim_rng_uniform(&r);
            m->phase[a][k] = 2.0 * M_PI * sim_rng_uniform(&r);
            m->amp[a][k] = (k < 3 ? 1.0 : 1.5) * (0.5 + sim_rng_uniform(&r));
            ss += 0.5 * m->amp[a][k] * m->amp[a][k];
        }
        /* per-axis RMS so that the vector RMS is the target */
        double target = a < 3 ? tremor_mm / sqrt(3.0) : tremor_deg * M_PI / 180.0 / sqrt(3.0);
        double scale = target / sqrt(ss);
        for (int k = 0; k < 4; k++) {
            m->amp[a][k] *= scale;
        }
    }
}

void sim_motion_at(const sim_motion *m, double t, double v[6])
{
    for (int a = 0; a < 6; a++) {
        double x = 0;
        for (int k = 0; k < 4; k++) {
            x += m->amp[a][k] * sin(2.0 * M_PI * m->freq[a][k] * t + m->phase[a][k]);
        }
        v[a] = x;
    }
}

void sim_motion_sequence(const sim_motion *m, const double *t_us, int n, double tremor_mm,
                         double tremor_deg, sim_rigid *out)
{
    double (*v)[6] = calloc((size_t)(n > 0 ? n : 1), sizeof *v);
    if (v == NULL) {
        for (int k = 0; k < n; k++) {
            sim_rigid_identity(&out[k]);
        }
        return;
    }
    double mean[6] = {0};
    for (int k = 0; k < n; k++) {
        sim_motion_at(m, t_us[k] * 1e-6, v[k]);
        for (int a = 0; a < 6; a++) {
            mean[a] += v[k][a] / n;
        }
    }
    double st = 0, sr = 0;
    for (int k = 0; k < n; k++) {
        for (int a = 0; a < 6; a++) {
            v[k][a] -= mean[a];
        }
        st += v[k][0] * v[k][0] + v[k][1] * v[k][1] + v[k][2] * v[k][2];
        sr += v[k][3] * v[k][3] + v[k][4] * v[k][4] + v[k][5] * v[k][5];
    }
    double ft = st > 0 ? tremor_mm / sqrt(st / n) : 0;
    double fr = sr > 0 ? tremor_deg * M_PI / 180.0 / sqrt(sr / n) : 0;
    for (int k = 0; k < n; k++) {
        for (int a = 0; a < 3; a++) {
            v[k][a] *= ft;
            v[k][a + 3] *= fr;
        }
        sim_rigid_from6(v[k], &out[k]);
    }
    free(v);
}

/* ---- the renderer ------------------------------------------------------------------------- */

struct sim_renderer {
    const sim_scene *sc;
    sim_optics o;
    sim_caster *caster;
    int W, H;
    float *dirs;            /* 3 per pixel, unit, camera frame */
    sim_geom g;
    bool have_pose;
    sim_rigid pose;
    double Rk[9], Tk[3];    /* camera_from_skin of the current pose */
    uint8_t need[2][SIGMA_BINS]; /* table bins the current pose needs, per axis */
    float *tab;             /* SIGMA_BINS tables */
    int tab_len;
    int tab_cols;           /* projector columns (axis) the table was built for */
    float *pat;             /* pattern column values (v^gamma) */
    float *rad;             /* radiance scratch (camera blur) */
    /* per-pixel table lookups for the current pose and axis (prep_axis) */
    int prep_axis;          /* -1: none */
    int32_t *lq, *sq;       /* table index (bin * len + q), or -1: no light */
    float *lf, *lw, *sf, *sw; /* fractions in u and in sigma; the same for the specular part */
    double t_geom, t_frames;
    int n_poses, n_frames;
};

static void geom_free(sim_geom *g)
{
    free(g->flags);
    free(g->z);
    memset(g, 0, sizeof *g);
}

static int geom_alloc(sim_geom *g, int W, int H)
{
    size_t n = (size_t)W * H;
    memset(g, 0, sizeof *g);
    g->width = W;
    g->height = H;
    g->flags = calloc(n, 1);
    g->z = sim_big_alloc(sizeof(float) * n * 14);
    if (g->flags == NULL || g->z == NULL) {
        geom_free(g);
        return -1;
    }
    g->u = g->z + n;
    g->v = g->u + n;
    g->su = g->v + n;
    g->sv = g->su + n;
    g->su0 = g->sv + n;
    g->sv0 = g->su0 + n;
    g->irr = g->sv0 + n;
    g->alb = g->irr + n;
    g->spec = g->alb + n;
    g->ts = g->spec + n;
    g->tt = g->ts + n;
    g->ndv = g->tt + n;
    g->cav = g->ndv + n;
    return 0;
}

void sim_renderer_destroy(sim_renderer *r)
{
    if (r == NULL) {
        return;
    }
    sim_caster_destroy(r->caster);
    free(r->dirs);
    geom_free(&r->g);
    free(r->tab);
    free(r->pat);
    free(r->rad);
    free(r->lq);
    free(r->lf);
    free(r);
}

sim_renderer *sim_renderer_create(const sim_scene *sc, const sim_optics *opt, char *err,
                                  size_t errlen)
{
    if (!sc->d.prepared) {
        fail(err, errlen, "renderer: the scene is not prepared");
        return NULL;
    }
    sim_renderer *r = calloc(1, sizeof *r);
    if (r == NULL) {
        fail(err, errlen, "renderer: out of memory");
        return NULL;
    }
    r->sc = sc;
    r->o = *opt;
    r->W = sc->rig.camera.width;
    r->H = sc->rig.camera.height;
    size_t n = (size_t)r->W * r->H;
    int maxcols = sc->rig.projector.width > sc->rig.projector.height ? sc->rig.projector.width
                                                                     : sc->rig.projector.height;
    r->tab_len = (maxcols + 2 * TAB_PAD) * TAB_RES;
    r->caster = sim_caster_create(sc);
    r->dirs = sim_big_alloc(sizeof(float) * 3 * n);
    r->tab = malloc(sizeof(float) * (size_t)SIGMA_BINS * (size_t)r->tab_len);
    r->pat = malloc(sizeof(float) * (size_t)maxcols);
    r->rad = sim_big_alloc(sizeof(float) * n);
    r->lq = sim_big_alloc(sizeof(int32_t) * 2 * n);
    r->lf = sim_big_alloc(sizeof(float) * 4 * n);
    r->prep_axis = -1;
    if (r->lq == NULL || r->lf == NULL) {
        sim_renderer_destroy(r);
        fail(err, errlen, "renderer: out of memory");
        return NULL;
    }
    r->sq = r->lq + n;
    r->lw = r->lf + n;
    r->sf = r->lw + n;
    r->sw = r->sf + n;
    if (r->caster == NULL || r->dirs == NULL || r->tab == NULL || r->pat == NULL || r->rad == NULL ||
        geom_alloc(&r->g, r->W, r->H) != 0) {
        sim_renderer_destroy(r);
        fail(err, errlen, "renderer: out of memory");
        return NULL;
    }
    /* camera rays through the distortion, once */
    for (int j = 0; j < r->H; j++) {
        for (int i = 0; i < r->W; i++) {
            pde_real x, y;
            if (pde_lens_undistort(&sc->rig.camera, (pde_real)i, (pde_real)j, &x, &y) != 0) {
                sim_renderer_destroy(r);
                fail(err, errlen, "renderer: the camera distortion is not invertible at pixel (%d, %d)", i, j);
                return NULL;
            }
            double l = sqrt(x * x + y * y + 1.0);
            float *d = r->dirs + 3 * ((size_t)j * r->W + i);
            d[0] = (float)(x / l);
            d[1] = (float)(y / l);
            d[2] = (float)(1.0 / l);
        }
    }
    return r;
}

const sim_geom *sim_renderer_geom(const sim_renderer *r)
{
    return &r->g;
}

void sim_renderer_timing(const sim_renderer *r, double *geom_s, double *frames_s, int *poses,
                         int *frames)
{
    *geom_s = r->t_geom;
    *frames_s = r->t_frames;
    *poses = r->n_poses;
    *frames = r->n_frames;
}

/* value noise in [-1, 1] on a lattice of `scale` mm */
static double vnoise(uint64_t seed, double x, double y)
{
    int64_t ix = (int64_t)x, iy = (int64_t)y;
    ix -= x < (double)ix;
    iy -= y < (double)iy;
    double fx = (double)ix, fy = (double)iy;
    double ax = x - fx, ay = y - fy;
    ax = ax * ax * (3.0 - 2.0 * ax);
    ay = ay * ay * (3.0 - 2.0 * ay);
    double v[4];
    for (int k = 0; k < 4; k++) {
        uint64_t h = sim_hash3(seed, ix + (k & 1), iy + (k >> 1));
        v[k] = (double)(h >> 11) * 0x1.0p-52 - 1.0;
    }
    double a = v[0] + (v[1] - v[0]) * ax, b = v[2] + (v[3] - v[2]) * ax;
    return a + (b - a) * ay;
}

/* The projector coordinates of a camera-frame point and their gradients with respect
 * to the point (the lens model differentiated: pinhole, Brown-Conrady, rig). */
static bool project_jac(const pde_rig *rig, const double Xc[3], double *u, double *v, double *zp,
                        double Ju[3], double Jv[3])
{
    pde_real Xcr[3] = {Xc[0], Xc[1], Xc[2]}, Xp[3], uu, vv;
    pde_rig_to_projector(rig, Xcr, Xp);
    *zp = Xp[2];
    const pde_lens *L = &rig->projector;
    if (pde_lens_project(L, Xp, &uu, &vv) != 0) {
        return false;
    }
    *u = uu;
    *v = vv;
    double iz = 1.0 / Xp[2], x = Xp[0] * iz, y = Xp[1] * iz;
    const pde_real *k = L->dist;
    double r2 = x * x + y * y;
    double rad = 1.0 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]));
    double drad = k[0] + r2 * (2.0 * k[1] + 3.0 * r2 * k[4]); /* d rad / d r^2 */
    double xdx = rad + 2.0 * x * x * drad + 2.0 * k[2] * y + 6.0 * k[3] * x;
    double xdy = 2.0 * x * y * drad + 2.0 * k[2] * x + 2.0 * k[3] * y;
    double ydx = 2.0 * x * y * drad + 2.0 * k[2] * x + 2.0 * k[3] * y;
    double ydy = rad + 2.0 * y * y * drad + 6.0 * k[2] * y + 2.0 * k[3] * x;
    /* d(x, y)/d Xp: x = Xp/Zp, y = Yp/Zp */
    double gx[3] = {iz, 0.0, -x * iz}, gy[3] = {0.0, iz, -y * iz};
    double gu[3], gv[3];
    for (int a = 0; a < 3; a++) {
        gu[a] = L->fx * (xdx * gx[a] + xdy * gy[a]);
        gv[a] = L->fy * (ydx * gx[a] + ydy * gy[a]);
    }
    /* d Xp / d Xc = R */
    for (int a = 0; a < 3; a++) {
        Ju[a] = gu[0] * rig->R[a] + gu[1] * rig->R[3 + a] + gu[2] * rig->R[6 + a];
        Jv[a] = gv[0] * rig->R[a] + gv[1] * rig->R[3 + a] + gv[2] * rig->R[6 + a];
    }
    return true;
}

static inline int sigma_bin(double s)
{
    int j = (int)(s / SIGMA_STEP);
    return j > SIGMA_BINS - 2 ? SIGMA_BINS - 2 : j;
}

/* True when the tissue blocks the projector's light to the background point Xc (camera
 * frame; Cp the projector centre, dist their distance): a ray from the point towards the
 * projector, in the skin frame of the current pose, that meets the tissue first. */
static bool bg_shadowed(const sim_renderer *r, const double *Rk, const double *Tk, const double Xc[3],
                        const double Cp[3], double dist)
{
    double Os[3], ds[3], dcam[3];
    for (int a = 0; a < 3; a++) {
        dcam[a] = (Cp[a] - Xc[a]) / dist;
    }
    for (int a = 0; a < 3; a++) {
        Os[a] = Rk[a] * (Xc[0] - Tk[0]) + Rk[3 + a] * (Xc[1] - Tk[1]) + Rk[6 + a] * (Xc[2] - Tk[2]);
        ds[a] = Rk[a] * dcam[0] + Rk[3 + a] * dcam[1] + Rk[6 + a] * dcam[2];
    }
    sim_hit h;
    return sim_cast(r->caster, Os, ds, &h) && h.lambda < dist;
}

int sim_renderer_set_pose(sim_renderer *r, const sim_rigid *motion)
{
    sim_rigid id;
    if (motion == NULL) {
        sim_rigid_identity(&id);
        motion = &id;
    }
    if (r->have_pose && memcmp(motion, &r->pose, sizeof *motion) == 0) {
        return 0;
    }
    double t0 = now_s();
    const sim_scene *sc = r->sc;
    const pde_rig *rig = &sc->rig;
    const sim_optics *o = &r->o;
    /* camera_from_skin = motion o pose: R = Rm R0, T = T0 + tm (rotation about the centre) */
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            r->Rk[3 * i + j] = motion->R[3 * i] * sc->d.R[j] + motion->R[3 * i + 1] * sc->d.R[3 + j] +
                               motion->R[3 * i + 2] * sc->d.R[6 + j];
        }
        r->Tk[i] = sc->d.T[i] + motion->t[i];
    }
    const double *Rk = r->Rk, *Tk = r->Tk;
    double Os[3], Cp[3], Cps[3];
    for (int i = 0; i < 3; i++) {
        Os[i] = -(Rk[i] * Tk[0] + Rk[3 + i] * Tk[1] + Rk[6 + i] * Tk[2]);
        /* projector centre in the camera frame: -R^T t */
        Cp[i] = -(rig->R[i] * rig->t[0] + rig->R[3 + i] * rig->t[1] + rig->R[6 + i] * rig->t[2]);
    }
    for (int i = 0; i < 3; i++) {
        double d0 = Cp[0] - Tk[0], d1 = Cp[1] - Tk[1], d2 = Cp[2] - Tk[2];
        Cps[i] = Rk[i] * d0 + Rk[3 + i] * d1 + Rk[6 + i] * d2;
    }
    memset(r->need, 0, sizeof r->need);
    const int W = r->W, H = r->H;
    const double ss_mm = o->subsurface_mm;
    const double def2 = o->defocus_px * o->defocus_px;
    const double skin = o->skin_albedo, bedal = o->bed_albedo;
    const uint64_t tex = sc->d.tex_seed;
    const double bg_z = o->background > 0 ? o->background * sc->pose.distance_mm : 0.0;
    const double cav_r = 0.5 * (sc->d.r_max + sc->d.r_min);
    const bool depth_defocus = o->focus_mm > 0 && (o->defocus_gain_px > 0 || o->camera_defocus_gain_px > 0);
    sim_geom *g = &r->g;
    for (int j = 0; j < H; j++) {
        for (int i = 0; i < W; i++) {
            size_t p = (size_t)j * W + i;
            const float *df = r->dirs + 3 * p;
            double dc[3] = {df[0], df[1], df[2]}, ds[3];
            for (int a = 0; a < 3; a++) {
                ds[a] = Rk[a] * dc[0] + Rk[3 + a] * dc[1] + Rk[6 + a] * dc[2];
            }
            sim_hit hit;
            g->flags[p] = 0;
            g->irr[p] = 0;
            g->spec[p] = 0;
            g->alb[p] = 0;
            g->su[p] = g->sv[p] = g->su0[p] = g->sv0[p] = 0;
            g->u[p] = g->v[p] = -1e6f;
            g->ndv[p] = 0;
            g->cav[p] = 0;
            bool bg = false;
            double Xc[3], nc[3], bf = 0, lam;
            if (!sim_cast(r->caster, Os, ds, &hit)) {
                g->z[p] = NAN;
                g->ts[p] = g->tt[p] = NAN;
                if (!(bg_z > 0) || !(dc[2] > 1e-6)) {
                    continue;
                }
                /* the background sheet (camera frame, facing the camera) */
                bg = true;
                lam = bg_z / dc[2];
                for (int a = 0; a < 3; a++) {
                    Xc[a] = lam * dc[a];
                }
                nc[0] = nc[1] = 0.0;
                nc[2] = -1.0;
                g->flags[p] = SIM_PX_BACKGROUND;
                g->ndv[p] = (float)dc[2];
                g->alb[p] = (float)o->background_albedo;
            } else {
                lam = hit.lambda;
                for (int a = 0; a < 3; a++) {
                    Xc[a] = hit.lambda * dc[a];
                }
                for (int a = 0; a < 3; a++) {
                    nc[a] = Rk[3 * a] * hit.n[0] + Rk[3 * a + 1] * hit.n[1] + Rk[3 * a + 2] * hit.n[2];
                }
                bool wound = hit.rho < 1.0;
                g->flags[p] = SIM_PX_HIT | (wound ? SIM_PX_WOUND : 0);
                g->ndv[p] = (float)fmax(0.0, -sim_dot3(nc, dc));
                g->z[p] = (float)Xc[2];
                g->ts[p] = (float)hit.s;
                g->tt[p] = (float)hit.t;
                /* albedo: bed darker, blended over ~2% of the radius at the margin */
                bf = (1.0 - hit.rho) / 0.02 + 0.5;
                bf = bf < 0 ? 0 : (bf > 1 ? 1 : bf);
                double as = skin, ab = bedal;
                if (o->texture) {
                    as *= 1.0 + 0.06 * vnoise(tex, hit.s / 0.6, hit.t / 0.6) +
                          0.05 * vnoise(tex ^ 1u, hit.s / 2.5, hit.t / 2.5);
                    if (bf > 0) {
                        ab *= 1.0 + 0.22 * vnoise(tex ^ 2u, hit.s / 0.35, hit.t / 0.35) +
                              0.15 * vnoise(tex ^ 3u, hit.s / 1.5, hit.t / 1.5);
                    }
                }
                g->alb[p] = (float)(as + (ab - as) * bf);
                if (o->interreflect > 0 && wound && hit.D > 0) {
                    g->cav[p] = (float)(o->interreflect * hit.D / (hit.D + cav_r));
                }
            }
            /* the projector */
            double u, v, zp, Ju[3], Jv[3];
            if (!project_jac(rig, Xc, &u, &v, &zp, Ju, Jv) || !isfinite(u) || !isfinite(v) ||
                fabs(u) > 1e5 || fabs(v) > 1e5) {
                continue;
            }
            g->u[p] = (float)u;
            g->v[p] = (float)v;
            double L[3] = {Cp[0] - Xc[0], Cp[1] - Xc[1], Cp[2] - Xc[2]};
            double dist = sqrt(sim_dot3(L, L));
            for (int a = 0; a < 3; a++) {
                L[a] /= dist;
            }
            double ndl = sim_dot3(nc, L);
            bool lit = ndl > 1e-3 && (bg ? !bg_shadowed(r, Rk, Tk, Xc, Cp, dist) : !sim_shadowed(r->caster, &hit, Cps));
            if (lit) {
                double cos_a = zp / dist;
                double fall = (Z_REF / zp) * (Z_REF / zp) / cos_a;
                g->flags[p] |= SIM_PX_LIT;
                g->irr[p] = (float)(ndl * fall);
                if (o->specular > 0 && bf > 0) {
                    double V[3] = {-Xc[0], -Xc[1], -Xc[2]}, Hh[3];
                    double vl = sqrt(sim_dot3(V, V));
                    for (int a = 0; a < 3; a++) {
                        Hh[a] = L[a] + V[a] / vl;
                    }
                    double hl = sqrt(sim_dot3(Hh, Hh));
                    double nh = sim_dot3(nc, Hh) / hl;
                    if (nh > 0.3) { /* below, nh^shininess is negligible (and pow slow) */
                        g->spec[p] = (float)(o->specular * bf * pow(nh, o->shininess) * fall);
                    }
                }
            }
            /* blur along u and v: subsurface through the tangent-plane Jacobian, and
             * the pixel footprint from ray differentials */
            double T1[3], T2[3], ax[3] = {1, 0, 0};
            if (fabs(nc[0]) > 0.9) {
                ax[0] = 0;
                ax[1] = 1;
            }
            sim_cross3(nc, ax, T1);
            double tl = sqrt(sim_dot3(T1, T1));
            for (int a = 0; a < 3; a++) {
                T1[a] /= tl;
            }
            sim_cross3(nc, T1, T2);
            double J00 = sim_dot3(Ju, T1), J01 = sim_dot3(Ju, T2), J10 = sim_dot3(Jv, T1), J11 = sim_dot3(Jv, T2);
            const double ssx = bg ? 0.0 : ss_mm; /* the sheet scatters no light under its surface */
            double ssu2 = ssx * ssx * (J00 * J00 + J01 * J01);
            double ssv2 = ssx * ssx * (J10 * J10 + J11 * J11);
            double pu2 = 0, pv2 = 0, ex_u = 0, ex_v = 0;
            if (!o->point_sample) {
                int ip = i + 1 < W ? i + 1 : i, im = i > 0 ? i - 1 : i;
                int jp = j + 1 < H ? j + 1 : j, jm = j > 0 ? j - 1 : j;
                const float *a1 = r->dirs + 3 * ((size_t)j * W + ip), *a0 = r->dirs + 3 * ((size_t)j * W + im);
                const float *b1 = r->dirs + 3 * ((size_t)jp * W + i), *b0 = r->dirs + 3 * ((size_t)jm * W + i);
                double ddx[3], ddy[3];
                for (int a = 0; a < 3; a++) {
                    ddx[a] = ((double)a1[a] - a0[a]) / (ip - im);
                    ddy[a] = ((double)b1[a] - b0[a]) / (jp - jm);
                }
                double nd = sim_dot3(nc, dc);
                if (fabs(nd) < 0.05) {
                    nd = nd < 0 ? -0.05 : 0.05;
                }
                double kx = sim_dot3(nc, ddx) / nd, ky = sim_dot3(nc, ddy) / nd;
                double dXx[3], dXy[3];
                for (int a = 0; a < 3; a++) {
                    dXx[a] = lam * (ddx[a] - kx * dc[a]);
                    dXy[a] = lam * (ddy[a] - ky * dc[a]);
                }
                double x1 = sim_dot3(T1, dXx), x2 = sim_dot3(T2, dXx), y1 = sim_dot3(T1, dXy), y2 = sim_dot3(T2, dXy);
                double dux = J00 * x1 + J01 * x2, duy = J00 * y1 + J01 * y2;
                double dvx = J10 * x1 + J11 * x2, dvy = J10 * y1 + J11 * y2;
                pu2 = (dux * dux + duy * duy) / 12.0;
                pv2 = (dvx * dvx + dvy * dvy) / 12.0;
                if (depth_defocus) {
                    /* camera defocus: its image-space sigma through the pixel's footprint */
                    double cs = o->camera_defocus_gain_px * fabs(1.0 - o->focus_mm / Xc[2]);
                    ex_u = cs * cs * (dux * dux + duy * duy);
                    ex_v = cs * cs * (dvx * dvx + dvy * dvy);
                }
            }
            if (depth_defocus) {
                double ps = o->defocus_gain_px * fabs(1.0 - o->focus_mm / zp);
                ex_u += ps * ps;
                ex_v += ps * ps;
                pu2 += ex_u;
                pv2 += ex_v;
            }
            g->su[p] = (float)sqrt(ssu2 + pu2);
            g->sv[p] = (float)sqrt(ssv2 + pv2);
            g->su0[p] = (float)sqrt(pu2);
            g->sv0[p] = (float)sqrt(pv2);
            if (lit) {
                for (int ax2 = 0; ax2 < 2; ax2++) {
                    double s1 = ax2 == 0 ? g->su[p] : g->sv[p];
                    int b = sigma_bin(sqrt(s1 * s1 + def2));
                    r->need[ax2][b] = r->need[ax2][b + 1] = 1;
                    if (g->spec[p] > 0) {
                        double s0 = ax2 == 0 ? g->su0[p] : g->sv0[p];
                        b = sigma_bin(sqrt(s0 * s0 + def2));
                        r->need[ax2][b] = r->need[ax2][b + 1] = 1;
                    }
                }
            }
        }
    }
    r->pose = *motion;
    r->have_pose = true;
    r->prep_axis = -1;
    r->t_geom += now_s() - t0;
    r->n_poses++;
    return 0;
}

/* ---- pattern tables ------------------------------------------------------------------------ */

static double Phi(double x)
{
    return 0.5 * erfc(-x * M_SQRT1_2);
}

/* Phi on [-7, 7] every 1/256 with linear interpolation (error < 2e-7) for the
 * edge sums; built once */
#define PHI_N (14 * 256 + 1)
static float g_phi[PHI_N];
static bool g_phi_ready;

static inline double Phi_fast(double x)
{
    if (x <= -7.0) {
        return 0.0;
    }
    if (x >= 7.0) {
        return 1.0;
    }
    double t = (x + 7.0) * 256.0;
    int i = (int)t;
    double f = t - i;
    return g_phi[i] + (g_phi[i + 1] - g_phi[i]) * f;
}

static void phi_init(void)
{
    if (!g_phi_ready) {
        for (int i = 0; i < PHI_N; i++) {
            g_phi[i] = (float)Phi(-7.0 + i / 256.0);
        }
        g_phi_ready = true;
    }
}

/* table of bin b for column values V[0..n) (0 outside): T[q] at u = q/8 - 0.5 - TAB_PAD */
static void build_bin(float *T, int len, const float *V, int n, int b, const int *edges, int nedges)
{
    double sigma = b * SIGMA_STEP;
    if (b == 0) {
        for (int q = 0; q < len; q++) {
            int c = q / TAB_RES - TAB_PAD;
            T[q] = (c >= 0 && c < n) ? V[c] : 0.0f;
        }
        return;
    }
    int K = (int)ceil(6.0 * sigma) + 1;
    double window_edges = (double)nedges * 12.0 * sigma / n;
    if (window_edges * 12.0 < 2.0 * K + 1.0) {
        /* few edges (binary patterns): B(u) = V(u - 6 sigma) + sum of edge steps */
        int e0 = 0;
        const double inv_sigma = 1.0 / sigma;
        phi_init();
        for (int q = 0; q < len; q++) {
            double u = (double)q / TAB_RES - 0.5 - TAB_PAD;
            double lo = u - 6.0 * sigma, hi = u + 6.0 * sigma;
            int cl = (int)floor(lo + 0.5);
            double acc = (cl >= 0 && cl < n) ? V[cl] : 0.0;
            /* edges[k] = column c where the value changes between c-1 and c (x = c - 0.5) */
            /* an edge at lo itself is already in acc: V[cl] is the value right of it */
            while (e0 < nedges && edges[e0] - 0.5 <= lo) {
                e0++;
            }
            for (int k = e0; k < nedges && edges[k] - 0.5 <= hi; k++) {
                int c = edges[k];
                double before = (c - 1 >= 0 && c - 1 < n) ? V[c - 1] : 0.0;
                double after = (c >= 0 && c < n) ? V[c] : 0.0;
                /* acc already holds the value left of the window; add this step's share */
                acc += (after - before) * Phi_fast((u - (c - 0.5)) * inv_sigma);
            }
            T[q] = (float)acc;
        }
        return;
    }
    /* convolution with the exact Gaussian-integrated weights per sub-pixel phase */
    double *w = malloc(sizeof(double) * TAB_RES * (size_t)(2 * K + 1));
    if (w == NULL) {
        return;
    }
    for (int ph = 0; ph < TAB_RES; ph++) {
        double f = (double)ph / TAB_RES;
        for (int dlt = -K; dlt <= K; dlt++) {
            w[ph * (2 * K + 1) + (dlt + K)] = Phi((dlt + 1.0 - f) / sigma) - Phi((dlt - f) / sigma);
        }
    }
    for (int q = 0; q < len; q++) {
        int m = q / TAB_RES, ph = q % TAB_RES;
        int c0 = m - TAB_PAD;
        const double *ww = w + ph * (2 * K + 1);
        double acc = 0;
        int dlo = -K, dhi = K;
        if (c0 + dlo < 0) {
            dlo = -c0;
        }
        if (c0 + dhi > n - 1) {
            dhi = n - 1 - c0;
        }
        for (int dlt = dlo; dlt <= dhi; dlt++) {
            acc += V[c0 + dlt] * ww[dlt + K];
        }
        T[q] = (float)acc;
    }
    free(w);
}

/* where each pixel reads the tables of one axis: index of the lower sample of the
 * lower sigma bin, and the fractions (in u and in sigma) */
static void prep_axis(sim_renderer *r, int axis, bool exact)
{
    const sim_scene *sc = r->sc;
    const sim_geom *g = &r->g;
    const int PW = sc->rig.projector.width, PH = sc->rig.projector.height;
    const int ncols = axis == 0 ? PW : PH, oth_n = axis == 0 ? PH : PW;
    const int len = (ncols + 2 * TAB_PAD) * TAB_RES;
    const double def2 = r->o.defocus_px * r->o.defocus_px;
    const size_t n = (size_t)r->W * r->H;
    for (size_t p = 0; p < n; p++) {
        r->lq[p] = r->sq[p] = -1;
        if (!(g->flags[p] & SIM_PX_LIT)) {
            continue;
        }
        double a = axis == 0 ? g->u[p] : g->v[p], other = axis == 0 ? g->v[p] : g->u[p];
        if (!(other >= -0.5 && other < oth_n - 0.5)) {
            continue;
        }
        if (exact) {
            int c = (int)floor(a + 0.5);
            r->lq[p] = (c >= 0 && c < ncols) ? c : -1;
            continue;
        }
        double x = (a + 0.5 + TAB_PAD) * TAB_RES;
        if (!(x >= 0) || x >= len - 1) {
            continue;
        }
        int q = (int)x;
        for (int part = 0; part < 2; part++) {
            if (part == 1 && !(g->spec[p] > 0)) {
                break;
            }
            double s1 = part == 0 ? (axis == 0 ? g->su[p] : g->sv[p]) : (axis == 0 ? g->su0[p] : g->sv0[p]);
            double bs = sqrt(s1 * s1 + def2) / SIGMA_STEP;
            int b = (int)bs;
            if (b > SIGMA_BINS - 2) {
                b = SIGMA_BINS - 2;
                bs = b + 1.0;
            }
            int32_t idx = (int32_t)((size_t)b * len + q);
            if (part == 0) {
                r->lq[p] = idx;
                r->lf[p] = (float)(x - q);
                r->lw[p] = (float)(bs - b);
            } else {
                r->sq[p] = idx;
                r->sf[p] = (float)(x - q);
                r->sw[p] = (float)(bs - b);
            }
        }
    }
}

static inline float table_read(const float *tab, int len, int32_t q, float f, float w)
{
    const float *t0 = tab + q, *t1 = t0 + len;
    float a = t0[0] + (t0[1] - t0[0]) * f;
    float c = t1[0] + (t1[1] - t1[0]) * f;
    return a + (c - a) * w;
}

static void gauss_blur(float *img, int W, int H, double sigma, float *tmp)
{
    int K = (int)ceil(3.0 * sigma);
    if (K < 1) {
        return;
    }
    double *k = malloc(sizeof(double) * (2 * K + 1));
    if (k == NULL) {
        return;
    }
    double s = 0;
    for (int i = -K; i <= K; i++) {
        k[i + K] = exp(-0.5 * i * i / (sigma * sigma));
        s += k[i + K];
    }
    for (int i = 0; i <= 2 * K; i++) {
        k[i] /= s;
    }
    for (int y = 0; y < H; y++) {
        for (int x = 0; x < W; x++) {
            double a = 0;
            for (int i = -K; i <= K; i++) {
                int xx = x + i < 0 ? 0 : (x + i >= W ? W - 1 : x + i);
                a += k[i + K] * img[(size_t)y * W + xx];
            }
            tmp[(size_t)y * W + x] = (float)a;
        }
    }
    for (int y = 0; y < H; y++) {
        for (int x = 0; x < W; x++) {
            double a = 0;
            for (int i = -K; i <= K; i++) {
                int yy = y + i < 0 ? 0 : (y + i >= H ? H - 1 : y + i);
                a += k[i + K] * tmp[(size_t)yy * W + x];
            }
            img[(size_t)y * W + x] = (float)a;
        }
    }
    free(k);
}

int sim_renderer_frame(sim_renderer *r, const pde_pattern *pat, double exposure_gain,
                       double gamma_override, uint64_t noise_seed, uint16_t *out)
{
    if (!r->have_pose && sim_renderer_set_pose(r, NULL) != 0) {
        return -1;
    }
    double t0 = now_s();
    const sim_scene *sc = r->sc;
    const sim_optics *o = &r->o;
    const sim_geom *g = &r->g;
    const int PW = sc->rig.projector.width, PH = sc->rig.projector.height;
    const double gamma = gamma_override > 0 ? gamma_override : o->gamma;
    int axis = (pat != NULL && (pat->kind == PDE_PATTERN_GRAY || pat->kind == PDE_PATTERN_PHASE) &&
                pat->axis == PDE_AXIS_Y) ? 1 : 0;
    int ncols = axis == 0 ? PW : PH;
    bool blank = pat == NULL || pat->kind == PDE_PATTERN_BLACK;
    if (!blank) {
        for (int c = 0; c < ncols; c++) {
            double v = pde_pattern_value(pat, c);
            r->pat[c] = (float)(v > 0 ? pow(v, gamma) : 0.0);
        }
    }
    bool exact = o->point_sample && o->defocus_px == 0 && o->subsurface_mm == 0;
    const int len = (ncols + 2 * TAB_PAD) * TAB_RES;
    if (!blank && !exact) {
        int *edges = malloc(sizeof(int) * (size_t)(ncols + 1));
        int ne = 0;
        if (edges == NULL) {
            return -1;
        }
        for (int c = 0; c <= ncols; c++) {
            float before = c > 0 ? r->pat[c - 1] : 0.0f, after = c < ncols ? r->pat[c] : 0.0f;
            if (before != after) {
                edges[ne++] = c;
            }
        }
        for (int b = 0; b < SIGMA_BINS; b++) {
            if (r->need[axis][b]) {
                build_bin(r->tab + (size_t)b * len, len, r->pat, ncols, b, edges, ne);
            }
        }
        free(edges);
    }
    int want = exact ? 2 + axis : axis;
    if (!blank && r->prep_axis != want) {
        prep_axis(r, axis, exact);
        r->prep_axis = want;
    }
    const size_t n = (size_t)r->W * r->H;
    float *rad = r->rad;
    const float amb = (float)o->ambient;
    const float *tab = r->tab;
    /* the sensor */
    const int bits = sc->sensor.bit_depth, black = sc->sensor.black_level;
    const double maxv = (double)((1 << bits) - 1);
    const double scale = o->exposure * (maxv - black) * exposure_gain;
    const double bitscale = ldexp(1.0, bits - 10);
    const double read2 = o->read_noise_dn * bitscale * o->read_noise_dn * bitscale;
    const double inv_e = o->e_per_dn > 0 ? 1.0 / (o->e_per_dn / bitscale) : 0.0;
    const bool noisy = read2 > 0 || inv_e > 0;
    const bool blur = o->camera_blur_px > 0;
    /* noise sigma by signal level, one entry per DN (the rounding of the level changes
     * sigma by less than 1/(4 S)) */
    const int nsd = (int)maxv + 2;
    float *sd = noisy ? malloc(sizeof(float) * (size_t)nsd) : NULL;
    if (noisy && sd == NULL) {
        return -1;
    }
    for (int k = 0; noisy && k < nsd; k++) {
        sd[k] = (float)sqrt(read2 + k * inv_e);
    }
    sim_rng rng;
    sim_rng_seed(&rng, noise_seed);
#define SENSE(radiance, dst) do { \
        double S_ = (radiance) * scale; \
        if (noisy) { \
            int k_ = S_ <= 0 ? 0 : (S_ >= nsd - 1 ? nsd - 1 : (int)S_); \
            S_ += sd[k_] * sim_rng_normal_fast(&rng); \
        } \
        double v_ = black + S_ + 0.5; \
        (dst) = (uint16_t)(v_ <= 0 ? 0 : (v_ >= maxv ? maxv : (int)v_)); \
    } while (0)
    /* interreflection: the mean direct light of the wound's lit pixels in this frame */
    float inter = 0;
    if (o->interreflect > 0 && !blank) {
        double acc = 0;
        size_t cnt = 0;
        for (size_t p = 0; p < n; p++) {
            int32_t q = r->lq[p];
            if ((g->flags[p] & SIM_PX_WOUND) && q >= 0) {
                float pv = exact ? r->pat[q] : table_read(tab, len, q, r->lf[p], r->lw[p]);
                acc += (double)g->alb[p] * (double)g->irr[p] * (double)pv;
                cnt++;
            }
        }
        inter = cnt > 0 ? (float)(acc / (double)cnt) : 0.0f;
    }
    for (size_t p = 0; p < n; p++) {
        float rv = 0;
        if (g->flags[p] & (SIM_PX_HIT | SIM_PX_BACKGROUND)) {
            float e = amb, sp = 0;
            int32_t q = blank ? -1 : r->lq[p];
            if (q >= 0) {
                float pv = exact ? r->pat[q] : table_read(tab, len, q, r->lf[p], r->lw[p]);
                e += g->irr[p] * pv;
                if (exact) {
                    sp = pv;
                } else if (r->sq[p] >= 0) {
                    sp = table_read(tab, len, r->sq[p], r->sf[p], r->sw[p]);
                }
            }
            if (inter > 0) {
                e += g->cav[p] * inter;
            }
            rv = g->alb[p] * e + g->spec[p] * sp;
        }
        if (blur) {
            rad[p] = rv;
        } else {
            SENSE(rv, out[p]);
        }
    }
    if (blur) {
        float *tmp = malloc(sizeof(float) * n);
        if (tmp == NULL) {
            return -1;
        }
        gauss_blur(rad, r->W, r->H, o->camera_blur_px, tmp);
        free(tmp);
        for (size_t p = 0; p < n; p++) {
            SENSE(rad[p], out[p]);
        }
    }
#undef SENSE
    free(sd);
    r->t_frames += now_s() - t0;
    r->n_frames++;
    return 0;
}

int sim_renderer_photo(sim_renderer *r, uint8_t *rgb)
{
    if (!r->have_pose && sim_renderer_set_pose(r, NULL) != 0) {
        return -1;
    }
    const sim_geom *g = &r->g;
    const sim_optics *o = &r->o;
    const double skin[3] = {0.87, 0.66, 0.55}, bed[3] = {0.62, 0.20, 0.18};
    size_t n = (size_t)r->W * r->H;
    for (size_t p = 0; p < n; p++) {
        uint8_t f = g->flags[p];
        if (!(f & SIM_PX_HIT)) {
            rgb[3 * p] = rgb[3 * p + 1] = rgb[3 * p + 2] = 20;
            continue;
        }
        bool wound = (f & SIM_PX_WOUND) != 0;
        const double *tint = wound ? bed : skin;
        double rel = g->alb[p] / (wound ? o->bed_albedo : o->skin_albedo);
        /* diffuse light from the camera side (a ring flash) */
        double shade = 0.35 + 0.65 * g->ndv[p];
        for (int c = 0; c < 3; c++) {
            double v = tint[c] * rel * shade;
            v = v <= 0 ? 0 : pow(v > 1 ? 1 : v, 1.0 / 2.2);
            rgb[3 * p + c] = (uint8_t)(255.0 * v + 0.5);
        }
    }
    return 0;
}
