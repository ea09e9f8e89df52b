/*
 * Ray casting against a scene's tissue (the skin with its wound), in the skin frame.
 *
 * The tissue is the set h >= D(s, t) in normal-offset coordinates. A ray is followed
 * from where it enters the shell of levels [min D, max D] around the lid (closed form
 * for the plane and the limb, sphere tracing for the heel). Pixels away from the
 * wound hit the lid there directly. Near the wound the ray is marched in steps no
 * longer than one cell of a grid in (s, t) that holds a lower bound of D over each
 * cell's neighbourhood: a step whose depth stays above that bound cannot meet the
 * bed and is skipped whole; other steps are sampled every 1/5 cell (0.05 mm) and the
 * crossing is refined by the Illinois method to 1e-7 mm. Features thinner than
 * 0.05 mm along a ray (grazing a wall edge) can be missed; nothing else is.
 */
#ifndef WOUNDSIM_RAYCAST_H
#define WOUNDSIM_RAYCAST_H

#include <stdbool.h>

#include "sim/scene.h"

typedef struct sim_caster sim_caster;

typedef struct sim_hit {
    double lambda;     /* distance along the unit ray, mm */
    double X[3];       /* skin-frame point */
    double s, t, h;    /* its normal-offset coordinates */
    double D;          /* the depth there (= h on the surface) */
    double rho;        /* normalised margin radius (< 1 in the wound) */
    double n[3];       /* outward unit normal of the tissue (skin frame) */
} sim_hit;

/* Builds the acceleration grid of a prepared scene (pose-independent). NULL when
 * out of memory. The scene must outlive the caster. */
sim_caster *sim_caster_create(const sim_scene *sc);
void sim_caster_destroy(sim_caster *c);

/* First hit of the ray O + lambda d (skin frame, |d| = 1) with the tissue.
 * Returns false when the ray misses (passes beside a limb or heel). */
bool sim_cast(const sim_caster *c, const double O[3], const double d[3], sim_hit *hit);

/* True when tissue blocks the segment from the surface point `hit` to the point L
 * (skin frame), e.g. the projector: a cast shadow. Attached shadow (the surface
 * facing away from L) is reported too. */
bool sim_shadowed(const sim_caster *c, const sim_hit *hit, const double L[3]);

/* Number of grid cells (for tests and statistics). */
long sim_caster_cells(const sim_caster *c);

#endif
