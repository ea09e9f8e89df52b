/*
 * Seeded random numbers for the simulator: every random choice (margin shape,
 * granulation, albedo texture, sensor noise, tremor, faults, trace jitter) draws from
 * a sim_rng seeded from the scene's seed, so a capture is a pure function of its
 * parameters. xoshiro256** (Blackman and Vigna) seeded through splitmix64.
 */
#ifndef WOUNDSIM_RNG_H
#define WOUNDSIM_RNG_H

#include <stdint.h>

typedef struct sim_rng {
    uint64_t s[4];
} sim_rng;

/* Seeds the generator; any seed (0 included) gives a good state. */
void sim_rng_seed(sim_rng *r, uint64_t seed);

/* A seed derived from a base seed and a stream number (for independent streams). */
uint64_t sim_rng_derive(uint64_t seed, uint64_t stream);

uint64_t sim_rng_u64(sim_rng *r);

/* Uniform in [0, 1). */
double sim_rng_uniform(sim_rng *r);

/* Standard normal (Box-Muller; exact, for the few draws outside the pixel loops). */
double sim_rng_normal(sim_rng *r);

/* Standard normal for the per-pixel noise: inverse-CDF table of 4096 intervals with
 * linear interpolation; tails are cut at |z| = 3.9 (probability 1e-4 of a draw that
 * far). About ten times faster than sim_rng_normal. */
double sim_rng_normal_fast(sim_rng *r);

/* A 64-bit hash of integer coordinates and a seed (for lattice noise). */
uint64_t sim_hash3(uint64_t seed, int64_t a, int64_t b);

#endif
