/*
 * A library of seeded random wounds within shape classes, for fitting and testing the
 * PDE wound templates (pdecore/template.h, issue 16): a training set and a separate test
 * set, drawn from different seed streams, besides the named scenes.
 *
 * Classes (the template's, pdecore/template.h):
 *   margin  ellipse, or irregular (host-sim's seeded log-radius Fourier series) with a
 *           roughness index = the series' RMS (sim_margin.irregularity), 0.04..0.20
 *   bed     bowl (half-ellipsoid), crater with steep walls (flat floor 0.3..0.7 of the
 *           radius, 3..15 mm deep), shallow abrasion (crater, floor 0.5..0.85, 0.3..1.5
 *           mm deep), sloped (the tilted bowl, g 0.2..0.8: the deepest point off-centre)
 *   skin    a plane, or (one wound in three) a limb of radius 35..80 mm with the wound's
 *           length along it (margin angle 90 +- 15 degrees)
 * Semi-axes: a 6..25 mm, b/a 0.5..1; depth (bowl, slope) 2..10 mm, at most 0.6 b. No
 * granulation. Every wound is a prepared sim_scene (sim_scene_prepare passed): its true
 * area, volume, perimeter, length, width and depth come from sim_truth_compute like the
 * named scenes'.
 *
 * Wound i of set s and class (m, b) is drawn from the seed
 * sim_rng_derive(SIM_LIB_SEED + s, (m * SIM_LIB_BEDS + b) * 1000003 + i); a draw that
 * fails sim_scene_prepare is drawn again from the next stream (bounded: 16 tries).
 */
#ifndef WOUNDSIM_LIBRARY_H
#define WOUNDSIM_LIBRARY_H

#include "pdecore/template.h"
#include "sim/scene.h"

#define SIM_LIB_SEED 0x5eed16u
#define SIM_LIB_MARGINS 2     /* 0 ellipse, 1 irregular */
#define SIM_LIB_BEDS 4        /* 0 bowl, 1 crater, 2 abrasion, 3 slope */

typedef enum sim_lib_set {
    SIM_LIB_TRAIN = 0,
    SIM_LIB_TEST = 1
} sim_lib_set;

/* What the template's user would know of a library wound besides L, W and D: its class,
 * the roughness index (0 for an ellipse) and the limb radius (0 for a plane). */
typedef struct sim_lib_wound {
    int margin, bed;
    double roughness;
    double limb_radius_mm;
} sim_lib_wound;

/* Wound i (>= 0) of a set and class. Fills sc (prepared) and, when w is not NULL, *w.
 * Returns 0, or -1 (class or set out of range, or no valid draw: never seen). */
int sim_lib_scene(sim_lib_set set, int margin, int bed, int i, sim_scene *sc,
                  sim_lib_wound *w);

/* The same wound and its truth (sim_truth_compute at the given resolution, 1..64; 2 is
 * within 1e-3 relative of the default's on the library's smooth shapes). Returns 0 or -1. */
struct sim_truth;
int sim_lib_truth(sim_lib_set set, int margin, int bed, int i, int resolution, sim_scene *sc,
                  sim_lib_wound *w, struct sim_truth *truth);

/* The template class of any scene (a named one too): margin ellipse or irregular (its
 * irregularity as the roughness, at most 0.4), bed bowl, slope, crater (abrasion when at
 * most 1.5 mm deep), skin a limb of the cylinder's radius or, on a heel, of its radius
 * around the body axis (an approximation: the template's skin is a cylinder). Returns 0,
 * or -1 for a scene without a wound. */
int sim_lib_classify(const sim_scene *sc, sim_lib_wound *w);

/* What the template builder is given for a library wound: the truth's length, width and
 * maximum depth, the wound's class, roughness and limb radius (no ruler error). */
void sim_lib_template_input(const sim_lib_wound *w, const struct sim_truth *truth,
                            pde_template_input *in);

/* Names of the classes ("ellipse", "irregular"; "bowl", "crater", "abrasion", "slope"):
 * pdecore/template's (the library's class numbers are the template's). */
const char *sim_lib_margin_name(int margin);
const char *sim_lib_bed_name(int bed);

#endif
