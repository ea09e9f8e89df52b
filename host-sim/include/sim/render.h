/*
 * The renderer: what the camera records while the projector shows a pattern on the
 * scene.
 *
 * Per pose it ray-casts every camera pixel once (through the camera's distortion) and
 * keeps, per pixel: the camera Z, where the projector's light comes from (projector
 * coordinates (u, v) through its distortion, shadows cast and attached as seen from
 * the projector), the irradiance factor (inverse square, obliquity), the albedo, the
 * specular factor and the blur the pattern undergoes there. A frame is then cheap:
 * for each pixel, the pattern blurred along its axis by that pixel's sigma, looked up
 * in tables built per pattern by convolving the projector's column staircase with
 * Gaussians (one table per quarter pixel of sigma, 1/8 projector pixel apart), times
 * the shading, plus ambient; then the sensor: shot and read noise, black level,
 * quantisation to bit_depth and saturation.
 *
 * The blur of a pixel along the pattern axis combines, as variances: the projector's
 * defocus (sigma in projector pixels), subsurface scattering (sigma in mm on the skin,
 * mapped through the local tangent-plane Jacobian of the projector coordinate), and
 * the camera pixel's footprint (a box, variance w^2/12 per image axis, w from ray
 * differentials), except at level 0 where pixels are point samples.
 */
#ifndef WOUNDSIM_RENDER_H
#define WOUNDSIM_RENDER_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "pdecore/pattern.h"
#include "sim/raycast.h"
#include "sim/scene.h"

/* Optical and sensor model. sim_optics_level fills the levels of docs/design.md; any field
 * may then be changed. */
typedef struct sim_optics {
    int level;              /* the level these values started from, 0..3 */
    bool point_sample;      /* pixels are point samples (no footprint blur) */
    double read_noise_dn;   /* read noise, DN at 10 bits (scaled by 2^(bits-10)) */
    double e_per_dn;        /* shot noise: electrons per DN at 10 bits; 0 = no shot noise */
    double ambient;         /* ambient irradiance, fraction of the projector's full white */
    double defocus_px;      /* projector defocus sigma, projector pixels */
    double subsurface_mm;   /* subsurface scattering sigma on the skin, mm */
    double camera_blur_px;  /* camera defocus sigma, camera pixels (separable, image space) */
    double specular;        /* specular strength on the wound bed (moist), 0 = none */
    double shininess;       /* Blinn-Phong exponent */
    bool texture;           /* albedo texture on skin and bed */
    double skin_albedo;     /* mean albedo of skin */
    double bed_albedo;      /* mean albedo of the wound bed (darker) */
    double gamma;           /* the projector emits v^gamma for linear value v: 1 when its
                               linearisation is right, 1.1 for a 10% gamma error */
    double exposure;        /* DN of albedo 1 under full white at 150 mm, as a fraction
                               of the range above black */
    double tremor_mm;       /* RMS hand tremor over the sequence (translation) */
    double tremor_deg;      /* RMS hand rotation */
    /* the real-camera level (4); every field 0 = off, as at levels 0-3 */
    double background;      /* a matte sheet facing the camera at this multiple of the pose's
                               distance (3: a wall three times further away), lit by the
                               projector through the tissue's shadow; 0 = none (rays that miss
                               the tissue see black) */
    double background_albedo;
    double focus_mm;        /* focal distance of camera and projector: depth-dependent
                               defocus on (0 = off) */
    double defocus_gain_px; /* projector defocus sigma (projector px) added, in variance, per
                               unit |1 - focus / z_p| (z_p the point's projector depth) */
    double camera_defocus_gain_px; /* camera defocus sigma (camera px) per unit |1 - focus / z|,
                               applied to the pattern through the pixel's projector footprint */
    double interreflect;    /* light re-reflected inside the bed: a bed pixel gets this times
                               its cavity factor D / (D + r) (D its depth, r the mean margin
                               radius) times its albedo times the mean direct light of the
                               wound's lit pixels in the same frame */
    double tremor_rms_mm;   /* hand tremor per unit time: RMS translation of 8-12 Hz sinusoids
                               (not rescaled per sequence: a shorter one sees less motion) */
    double drift_mm_s;      /* hand drift per unit time: speed in mm/s, seeded direction */
} sim_optics;

/* Levels of docs/design.md ("The simulator's realism levels"):
 *   0 ideal      no noise, blur, gamma error or motion; point-sampled pixels
 *   1 bench      read noise 2 DN at 10 bits, shot noise at 8 e-/DN, ambient 3%,
 *                projector defocus sigma 0.7 projector pixels
 *   2 skin       level 1 plus subsurface blur sigma 0.3 mm, a specular highlight on the
 *                bed, albedo texture
 *   3 hand-held  level 2 plus hand tremor 0.3 mm RMS (and 0.1 degree) over the
 *                sequence and a projector gamma error of 10%
 *   4 real       a real camera in a nurse's hand: level 2's skin with ambient 5%, a
 *                dim wall at 2x the distance (albedo 0.5) catching the patterns (at 3x,
 *                with this rig's 20-degree toe-in, the wall beside a limb or heel is all
 *                in its shadow or outside the projector's field), depth-
 *                dependent defocus (focus 150 mm; projector +6 px, camera +3 px sigma per
 *                unit |1 - focus/z|), a moist bed (specular 1.5, exponent 60) that
 *                saturates, a projector gamma error of 15%, interreflection 1 (the
 *                cavity factor as the bed's view factor of itself), and hand motion per unit time: tremor 0.2 mm RMS at 8-12 Hz plus a
 *                drift of 1 mm/s (no per-sequence rescaling). Lens distortion comes with
 *                the rig (sim_rig_named "opencv46", which woundsim and the sim backend
 *                select at this level unless told otherwise).
 * Returns 0, or -1 for a level outside 0..4. */
#define SIM_LEVEL_REAL 4
int sim_optics_level(int level, sim_optics *o);

/* "0".."4" or "real" to the level; -1 when neither. */
int sim_level_parse(const char *s);

/* ---- rigid motion of the scene relative to the rig (hand motion) --------------------- */

/* X' = R (X - c) + c + t in the camera frame, c = the wound centre at the nominal pose. */
typedef struct sim_rigid {
    double R[9];
    double t[3];
} sim_rigid;

void sim_rigid_identity(sim_rigid *m);
/* From a translation (mm) and a rotation vector (radians). */
void sim_rigid_from6(const double v[6], sim_rigid *m);

/* A tremor trajectory: per axis, three physiological-tremor sinusoids (6-12 Hz) and a
 * slow drift (0.5-2 Hz) with seeded amplitudes and phases, scaled so that the RMS
 * translation is tremor_mm and the RMS rotation tremor_deg over long times. */
typedef struct sim_motion {
    double amp[6][4], freq[6][4], phase[6][4];
} sim_motion;

void sim_motion_init(sim_motion *m, uint64_t seed, double tremor_mm, double tremor_deg);
/* Translation (mm) and rotation vector (rad) at time t (seconds). */
void sim_motion_at(const sim_motion *m, double t_s, double v[6]);
/* The poses of a sequence of n frames at times t_us[], centred on their mean and
 * rescaled so that the sequence's RMS is exactly tremor_mm / tremor_deg (so that the
 * nominal pose, where the truth is, is the sequence's mean). */
void sim_motion_sequence(const sim_motion *m, const double *t_us, int n, double tremor_mm,
                         double tremor_deg, sim_rigid *out);

/* Hand motion per unit time (the real level): per axis three sinusoids at 8-12 Hz with
 * seeded amplitudes and phases, scaled so that the vector RMS over long times is
 * rms_mm, plus a drift at drift_mm_s along a seeded unit direction. Translation only. */
typedef struct sim_hand {
    double amp[3][3], freq[3][3], phase[3][3];
    double dir[3];
    double drift_mm_s;
} sim_hand;

void sim_hand_init(sim_hand *h, uint64_t seed, double rms_mm, double drift_mm_s);
/* The translation (mm) at time t (seconds). */
void sim_hand_at(const sim_hand *h, double t_s, double v[3]);
/* The mean translation over n frames at t0 + k period (seconds), k = 0..n-1. */
void sim_hand_mean(const sim_hand *h, double t0_s, double period_s, int n, double mean[3]);
/* Composes the hand's translation at t minus `mean` onto m (m.t += v - mean). */
void sim_hand_apply(const sim_hand *h, double t_s, const double mean[3], sim_rigid *m);

/* ---- per-pixel geometry of one pose ---------------------------------------------------- */

#define SIM_PX_HIT 1u     /* the ray hits the tissue */
#define SIM_PX_WOUND 2u   /* ... inside the margin */
#define SIM_PX_LIT 4u     /* the projector's light reaches the point */
#define SIM_PX_BACKGROUND 8u /* the ray misses the tissue and meets the background sheet
                                (never with SIM_PX_HIT; z stays NaN: not tissue) */

typedef struct sim_geom {
    int width, height;
    uint8_t *flags;   /* SIM_PX_* */
    float *z;         /* camera Z, mm; NaN where nothing is hit */
    float *u, *v;     /* projector coordinates of the hit */
    float *su, *sv;   /* pattern blur sigma along u and v, projector px, without defocus */
    float *su0, *sv0; /* the same without subsurface scattering (for the specular part) */
    float *irr;       /* projector irradiance factor (1 = facing at 150 mm; 0 in shadow) */
    float *alb;       /* albedo */
    float *spec;      /* specular factor */
    float *ts, *tt;   /* (s, t) of the hit (material coordinates) */
    float *ndv;       /* cosine between the surface normal and the view direction */
    float *cav;       /* interreflection factor (optics.interreflect x cavity), 0 off the bed */
} sim_geom;

typedef struct sim_renderer sim_renderer;

/* Creates a renderer for a prepared scene (both must outlive it). NULL on failure with
 * a reason in err. */
sim_renderer *sim_renderer_create(const sim_scene *sc, const sim_optics *opt, char *err,
                                  size_t errlen);
void sim_renderer_destroy(sim_renderer *r);

/* Computes the per-pixel geometry for the nominal pose moved by `motion` (NULL: the
 * nominal pose). Cached: the same motion twice costs nothing. Returns 0 or -1. */
int sim_renderer_set_pose(sim_renderer *r, const sim_rigid *motion);
const sim_geom *sim_renderer_geom(const sim_renderer *r);

/* Renders the pattern at the current pose into out[width * height] (row-major,
 * values 0 .. 2^bit_depth - 1). exposure_gain scales the signal (exposure time x
 * analogue gain relative to nominal; 1 = nominal). noise_seed seeds this frame's
 * sensor noise. The projector's light is v^gamma of the pattern's linear value v;
 * gamma_override > 0 replaces the optics' gamma for this frame (fault injection).
 * pattern == NULL renders the projector blanked. Returns 0 or -1. */
int sim_renderer_frame(sim_renderer *r, const pde_pattern *pattern, double exposure_gain,
                       double gamma_override, uint64_t noise_seed, uint16_t *out);

/* A colour photograph (8-bit RGB) at the current pose under diffuse white light:
 * skin and bed tinted, for the capture's optional photo. */
int sim_renderer_photo(sim_renderer *r, uint8_t *rgb);

/* CPU time spent (seconds, of the calling thread) in geometry and in frames since
 * creation. */
void sim_renderer_timing(const sim_renderer *r, double *geom_s, double *frames_s, int *poses,
                         int *frames);

#endif
