/*
 * A healing series with known truth: one capture per visit of a wound that heals by
 * host-sim's own model (docs/host-sim.md, "Healing series"), independent of anything
 * the firmware fits:
 *
 *   r(phi, t) = r0(phi) exp(-c t) - v g(phi) H(t)
 *
 * r0 is the first visit's margin (the scene's), c = K/4 a contraction towards the
 * centre, g(phi) = 1 + three seeded low harmonics (the edge advances faster on some
 * sides than others, by up to about 2:1), H(t) the time integral of a seeded slow
 * modulation 1 + 0.25 sin(2 pi t / 30 d + chi) of the advance's speed, and v chosen so
 * that the area at the last visit is A0 exp(-K T): the area falls at roughly the rate K
 * but not exactly exponentially, and the margin is not a scaled copy of the first.
 * The radius never falls below 15% of the contracted first margin. The depth scales
 * with the margin's mean radius. Each visit's margin is written as an explicit
 * log-radius Fourier series (sim_margin.shape_*, 16 harmonics) and its truth comes from
 * the geometry (sim/truth.h), like any scene's.
 */
#ifndef WOUNDSIM_SERIES_H
#define WOUNDSIM_SERIES_H

#include <stdint.h>
#include <stdio.h>

#include "sim/scene.h"

#define SIM_SERIES_MAX_VISITS 52

typedef struct sim_series_model {
    double k_per_day;        /* K */
    double contraction;      /* c, per day */
    double advance_mm_per_day; /* v */
    double g_cos[4], g_sin[4]; /* g(phi) = 1 + sum_k g_cos[k] cos k phi + g_sin[k] sin k phi */
    double mod_phase;        /* chi */
    double r0[256];          /* the first margin at 256 angles, mm */
    double mean_r0;
} sim_series_model;

/* The model for a prepared scene with an irregular or elliptic margin, K (0..0.2 per
 * day) and the last visit's day; seed picks g and chi. Returns 0 or -1 with a reason. */
int sim_series_model_init(const sim_scene *base, double k_per_day, double last_day, uint64_t seed,
                          sim_series_model *m, char *err, size_t errlen);

/* The margin radius at angle phi on day t (mm). */
double sim_series_radius(const sim_series_model *m, double phi, double day);

/* The scene of day t: base with the healed margin and depth, prepared. Returns 0 or -1. */
int sim_series_scene(const sim_scene *base, const sim_series_model *m, double day, sim_scene *out,
                     char *err, size_t errlen);

/* `woundsim series ...` (sim/cli.h's conventions: exit status 0, 1 or 2). */
int sim_series_main(int argc, char **argv, FILE *out, FILE *errs);

#endif
