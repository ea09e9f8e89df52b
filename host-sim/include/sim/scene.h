/*
 * Simulated scenes: a skin surface (the lid) carrying a wound, seen by the rig.
 *
 * Geometry lives in the skin frame: origin at the wound centre on the skin, e1 (s)
 * across, e2 (t) along the body axis towards the head, e3 the skin's outward normal.
 * Every surface has normal-offset coordinates (s, t, h): the lid point P(s, t), its
 * outward unit normal N(s, t), and h = the depth below the lid along -N, so that the
 * point is P(s, t) - h N(s, t). (s, t) are arc lengths through the wound centre.
 *
 *   plane     P = (s, t, 0)
 *   cylinder  a limb of radius R whose axis runs along e2 (s = R theta)
 *   heel      a torus patch, doubly curved: radius `across` around e2 and radius
 *             `along` in the (e2, e3) plane (s = across * psi, t = along * phi)
 *
 * The margin is a star-shaped closed curve in the (s, t) plane about the centre,
 * r = r_m(phi) in polar coordinates (ellipse, or an ellipse times exp of a seeded
 * random Fourier series or of a given one), and rho = r / r_m(phi) is 1 on it. The bed is the lid
 * offset by the depth D(s, t) along the lid normal, D = 0 outside the margin:
 *
 *   bowl    D = C sqrt(1 - rho^2)      (half-ellipsoid for an elliptic margin)
 *   crater  D = C inside rho < f, C sqrt(1 - ((rho - f)/(1 - f))^2) on the wall
 *   slope   the bowl tilted: D = C sqrt(1 - rho^2) (1 + g xi)/(1 + |g|), xi in [-1, 1]
 *           the normalised position along the slope direction
 *   minus, optionally, granulation: seeded smooth bumps of height `granulation_mm`
 *   windowed by (1 - rho^2)^2; where they exceed the profile the bed is raised above
 *   the lid (hypergranulation).
 *
 * A scene also holds the rig (calibration), the pose of the skin in the camera frame,
 * the sensor and the seed. sim_scene_prepare derives what the evaluation needs (Fourier
 * coefficients, bounds) and must be called after any field changes.
 */
#ifndef WOUNDSIM_SCENE_H
#define WOUNDSIM_SCENE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "pdecore/camera.h"

#define SIM_NAME_MAX 64
#define SIM_MAX_HARMONICS 16

typedef enum sim_surface_kind {
    SIM_SURFACE_PLANE = 0,
    SIM_SURFACE_CYLINDER = 1,
    SIM_SURFACE_HEEL = 2
} sim_surface_kind;

typedef enum sim_margin_kind {
    SIM_MARGIN_NONE = 0,      /* no wound */
    SIM_MARGIN_ELLIPSE = 1,
    SIM_MARGIN_IRREGULAR = 2
} sim_margin_kind;

typedef enum sim_profile_kind {
    SIM_PROFILE_BOWL = 0,
    SIM_PROFILE_CRATER = 1,
    SIM_PROFILE_SLOPE = 2
} sim_profile_kind;

typedef struct sim_surface {
    sim_surface_kind kind;
    double radius_mm;        /* cylinder: 20..200 (a limb: 40..60) */
    double across_mm;        /* heel: radius around the body axis, 15..100 */
    double along_mm;         /* heel: radius along the body axis, >= across_mm, <= 300 */
} sim_surface;

typedef struct sim_margin {
    sim_margin_kind kind;
    double a_mm, b_mm;       /* semi-axes, 1..60 mm (a along direction angle_deg) */
    double angle_deg;        /* direction of a, from e1 towards e2 */
    int harmonics;           /* irregular: Fourier harmonics 2..harmonics, 2..16 */
    double irregularity;     /* irregular: RMS of the log-radius perturbation, 0..0.4 */
    /* irregular, explicit shape: when shape_n > 0 (1..SIM_MAX_HARMONICS) the log-radius
     * series is sum over k = 0..shape_n of shape_cos[k] cos k phi + shape_sin[k] sin k phi
     * (|coefficient| <= 2; k = 0 and 1 included) instead of the seeded one, and
     * harmonics/irregularity are not used. woundsim series draws healed margins so. */
    int shape_n;
    double shape_cos[SIM_MAX_HARMONICS + 1], shape_sin[SIM_MAX_HARMONICS + 1];
} sim_margin;

typedef struct sim_profile {
    sim_profile_kind kind;
    double depth_mm;         /* C: 0.05..40 */
    double floor;            /* crater: flat fraction f of the radius, 0..0.95 */
    double slope;            /* slope: g, -0.95..0.95 */
    double slope_angle_deg;  /* slope: direction of increasing depth, from e1 */
    double granulation_mm;   /* bump height, 0 (none) .. 5 */
    double granulation_cell_mm; /* bump spacing, 0.5..10 */
} sim_profile;

/* Where the skin is: the wound centre at `distance_mm` along the camera's optical axis
 * (plus offsets), the skin normal facing the camera, then tilted about the camera's x
 * and y axes and rolled about the skin normal. */
typedef struct sim_pose {
    double distance_mm;      /* 60..400 */
    double offset_mm[2];     /* wound centre x, y in the camera frame, |.| <= 100 */
    double tilt_x_deg;       /* about the camera x axis, |.| <= 70 */
    double tilt_y_deg;       /* about the camera y axis, |.| <= 70 */
    double roll_deg;         /* about the skin normal (turns the body axis) */
} sim_pose;

typedef struct sim_sensor {
    int bit_depth;           /* 8..16 */
    int black_level;         /* 0 <= black_level < 2^bit_depth */
} sim_sensor;

typedef struct sim_scene {
    char name[SIM_NAME_MAX];
    uint64_t seed;
    sim_surface surface;
    sim_margin margin;
    sim_profile profile;
    sim_pose pose;
    sim_sensor sensor;
    pde_rig rig;

    /* derived by sim_scene_prepare (read-only for callers) */
    struct {
        double ca, sa;                       /* cos, sin of the margin angle */
        double fa[SIM_MAX_HARMONICS + 1];    /* log-radius Fourier cos coefficients */
        double fb[SIM_MAX_HARMONICS + 1];    /* sin coefficients */
        double r_max, r_min;                 /* bounds of r_m(phi), mm */
        double d_max;                        /* max of D over the wound (bound), mm */
        double d_min;                        /* min of D (< 0 with raised granulation) */
        double slope_c, slope_s;             /* slope direction */
        double R[9], T[3];                   /* camera_from_skin: X_cam = R X_skin + T */
        uint64_t gran_seed, tex_seed;
        bool prepared;
    } d;
} sim_scene;

/* Lid geometry at (s, t): point, first derivatives, normal and its derivatives,
 * area element J = |P_s x P_t|, mean curvature H and Gaussian curvature K (positive
 * for a convex lid with the outward normal). */
typedef struct sim_lid {
    double P[3], Ps[3], Pt[3];
    double N[3], Ns[3], Nt[3];
    double J, H, K;
} sim_lid;

/* ---- construction ------------------------------------------------------------------- */

/* A plane with no wound, the capture-format example's rig (camera 1280x800,
 * fx = fy = 1400; projector 1024x768, fx = fy = 1200, 60 mm baseline, 20 degree toe-in),
 * the skin at 150 mm facing the camera, 10-bit sensor with black level 16, seed 1. */
void sim_scene_default(sim_scene *sc);

/* The capture-format example's rig. */
void sim_rig_default(pde_rig *rig);

/* Named rigs (camera, projector and sensor; the scene's shape and pose stay):
 *   default    sim_rig_default, 10-bit sensor with black level 16
 *   opencv46   the default with lens distortion on both: camera dist [-0.08, 0.05,
 *              0.0005, -0.0003, 0], projector [0.03, -0.01, 0, 0, 0] (a common
 *              calibrated rig; the 46-frame capture of issue 11)
 *   real-gray  a 1688x1352 8-bit camera (fx = fy = 1400, black level 2) and a projector
 *              1824x1140 with fx = fy = 2800, 60 mm to the right, toed in 20 degrees: Gray
 *              bit 1's 4-column stripes are about 2 camera pixels at 150 mm
 * Returns 0, or -1 for an unknown name. */
int sim_rig_named(const char *name, sim_scene *sc);

/* The rig a render takes when none is named: the pattern set's ("real-gray" and
 * "opencv46" name their rigs), else "opencv46" at the real level (4), else NULL (keep
 * the scene's). */
const char *sim_rig_for(const char *patterns, int level);

/* Built-in scenes. sim_scene_builtin returns 0, or -1 for an unknown name. */
int sim_scene_builtin(const char *name, sim_scene *sc);
int sim_scene_builtin_count(void);
const char *sim_scene_builtin_name(int i);
const char *sim_scene_builtin_summary(int i);

/* Validates every field against the ranges above and the geometry (the wound must fit
 * on the front of the surface, the depth must stay below the curvature radius, the
 * camera must be outside the skin), then derives the evaluation data.
 * Returns 0, or -1 with a one-line reason in err ("margin.a_mm: must be in [1, 60]"). */
int sim_scene_prepare(sim_scene *sc, char *err, size_t errlen);

/* ---- scene files (JSON) --------------------------------------------------------------- */

/* Applies a JSON scene object onto sc (keys absent keep their values): see
 * docs/host-sim.md for the keys. Unknown keys are errors (a typo must not pass
 * silently). A capture's woundsim.json is accepted too (its "scene" is used), so a
 * capture can be rendered again. Returns 0 or -1 with the reason (naming the key). */
int sim_scene_from_json(sim_scene *sc, const char *json_text, char *err, size_t errlen);
/* Reads a scene file: "builtin" names a built-in scene to start from, then the rest
 * applies on top. Returns 0 or -1 (file unreadable, malformed, bad key). */
int sim_scene_load(const char *path, sim_scene *sc, char *err, size_t errlen);
/* The scene as a JSON object (malloc'ed string; free it), loadable by sim_scene_load. */
char *sim_scene_to_json(const sim_scene *sc);

/* Text names of the kinds ("plane", "ellipse", "bowl"...), and the reverse (-1 when
 * unknown). */
const char *sim_surface_name(sim_surface_kind k);
const char *sim_margin_name(sim_margin_kind k);
const char *sim_profile_name(sim_profile_kind k);
int sim_surface_parse(const char *s);
int sim_margin_parse(const char *s);
int sim_profile_parse(const char *s);

/* ---- evaluation (after sim_scene_prepare) ---------------------------------------------- */

/* Lid geometry at (s, t). */
void sim_lid_eval(const sim_scene *sc, double s, double t, sim_lid *lid);

/* Normal-offset coordinates of a skin-frame point. Optionally (grad != NULL) the
 * gradients of s, t and h: grad[0..2] = grad s, [3..5] = grad t, [6..8] = grad h.
 * Returns false when the point has no valid coordinates (on a surface's axis). */
bool sim_local(const sim_scene *sc, const double X[3], double *s, double *t, double *h,
               double grad[9]);

/* Margin radius r_m(phi) and its derivative dr_m/dphi. */
void sim_margin_radius(const sim_scene *sc, double phi, double *r, double *dr);

/* Depth D at (s, t) (0 outside the margin), its gradient (optional) and rho
 * (optional; > 1 outside, 0 at the centre, infinite with no margin). */
double sim_depth(const sim_scene *sc, double s, double t, double grad[2], double *rho);

/* The same from known polar data at (s, t): rho and its gradient (for integrators that
 * walk in (rho, phi); grad rho = (cos phi, sin phi)/r_m - r_m'/r_m^2 (-sin phi, cos phi)). */
double sim_depth_rho(const sim_scene *sc, double s, double t, double rho, const double grho[2],
                     double grad[2]);

/* The skin-frame <-> camera-frame rigid transform of the scene's pose. */
void sim_skin_to_camera(const sim_scene *sc, const double Xs[3], double Xc[3]);
void sim_camera_to_skin(const sim_scene *sc, const double Xc[3], double Xs[3]);
/* Directions (no translation). */
void sim_skin_dir_to_camera(const sim_scene *sc, const double ds[3], double dc[3]);
void sim_camera_dir_to_skin(const sim_scene *sc, const double dc[3], double ds[3]);

/* The largest speed of the (s, t) coordinates per millimetre of motion, for points
 * with depth in [h_lo, h_hi] and |s| <= s_ext (the ray-marching step bound). */
double sim_param_speed(const sim_scene *sc, double h_lo, double h_hi, double s_ext);

/* The validation suite's poses (woundsim suite, tools/accuracy): 'a' leaves the scene's
 * default (facing at 150 mm); 'b' tilts it (140 mm, 15 deg about x, -12 about y, rolled
 * 25 deg, offset 4/-3 mm). */
void sim_suite_pose(char pose, sim_scene *sc);

/* Scales the camera's size (rounded, at least 1 pixel) and its focal length and
 * principal point by f: the same view at another resolution (woundsim's --camera-scale,
 * fast previews, tests and the fuzzers). */
void sim_scene_scale_camera(sim_scene *sc, double f);

#endif
