/*
 * xoshiro256** with splitmix64 seeding, and the normal deviates the renderer uses.
 */
#include "sim/rng.h"

#include <math.h>
#include <stdbool.h>

static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

void sim_rng_seed(sim_rng *r, uint64_t seed)
{
    uint64_t x = seed;
    for (int i = 0; i < 4; i++) {
        r->s[i] = splitmix64(&x);
    }
}

uint64_t sim_rng_derive(uint64_t seed, uint64_t stream)
{
    uint64_t x = seed ^ (stream * 0xd1b54a32d192ed03ull);
    splitmix64(&x);
    return splitmix64(&x);
}

static inline uint64_t rotl(uint64_t x, int k)
{
    return (x << k) | (x >> (64 - k));
}

uint64_t sim_rng_u64(sim_rng *r)
{
    uint64_t *s = r->s;
    uint64_t result = rotl(s[1] * 5u, 7) * 9u;
    uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
}

double sim_rng_uniform(sim_rng *r)
{
    return (double)(sim_rng_u64(r) >> 11) * 0x1.0p-53;
}

double sim_rng_normal(sim_rng *r)
{
    double u1 = 1.0 - sim_rng_uniform(r); /* (0, 1] */
    double u2 = sim_rng_uniform(r);
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

/* Inverse normal CDF (Acklam's rational approximation refined by one Halley step),
 * used only to build the table. */
static double inv_norm_cdf(double p)
{
    static const double a[6] = {-3.969683028665376e+01, 2.209460984245205e+02,
                                -2.759285104469687e+02, 1.383577518672690e+02,
                                -3.066479806614716e+01, 2.506628277459239e+00};
    static const double b[5] = {-5.447609879822406e+01, 1.615858368580409e+02,
                                -1.556989798598866e+02, 6.680131188771972e+01,
                                -1.328068155288572e+01};
    static const double c[6] = {-7.784894002430293e-03, -3.223964580411365e-01,
                                -2.400758277161838e+00, -2.549732539343734e+00,
                                4.374664141464968e+00, 2.938163982698783e+00};
    static const double d[4] = {7.784695709041462e-03, 3.224671290700398e-01,
                                2.445134137142996e+00, 3.754408661907416e+00};
    double q, x;
    if (p < 0.02425) {
        q = sqrt(-2.0 * log(p));
        x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
            ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0);
    } else if (p > 1.0 - 0.02425) {
        q = sqrt(-2.0 * log(1.0 - p));
        x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
            ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0);
    } else {
        q = p - 0.5;
        double rr = q * q;
        x = (((((a[0] * rr + a[1]) * rr + a[2]) * rr + a[3]) * rr + a[4]) * rr + a[5]) * q /
            (((((b[0] * rr + b[1]) * rr + b[2]) * rr + b[3]) * rr + b[4]) * rr + 1.0);
    }
    double e = 0.5 * erfc(-x / sqrt(2.0)) - p;
    double u = e * sqrt(2.0 * 3.141592653589793) * exp(x * x / 2.0);
    return x - u / (1.0 + x * u / 2.0);
}

#define NTAB 4096
static double g_tab[NTAB + 1];
static bool g_tab_ready;

static void build_table(void)
{
    /* knots at probabilities spread evenly, clamped in the tails at |z| = 3.9 */
    for (int i = 0; i <= NTAB; i++) {
        double p = (double)i / NTAB;
        double z;
        if (i == 0) {
            z = -3.9;
        } else if (i == NTAB) {
            z = 3.9;
        } else {
            z = inv_norm_cdf(p);
        }
        g_tab[i] = z < -3.9 ? -3.9 : (z > 3.9 ? 3.9 : z);
    }
    g_tab_ready = true;
}

double sim_rng_normal_fast(sim_rng *r)
{
    if (!g_tab_ready) {
        build_table(); /* idempotent: a race would only build the same table twice */
    }
    uint64_t x = sim_rng_u64(r);
    unsigned i = (unsigned)(x >> 52);               /* 12 bits: the interval */
    double f = (double)((x >> 20) & 0xffffffffu) * 0x1.0p-32; /* position inside it */
    return g_tab[i] + (g_tab[i + 1] - g_tab[i]) * f;
}

uint64_t sim_hash3(uint64_t seed, int64_t a, int64_t b)
{
    uint64_t x = seed ^ ((uint64_t)a * 0x9e3779b97f4a7c15ull) ^ ((uint64_t)b * 0xc2b2ae3d27d4eb4full);
    x ^= x >> 33;
    x *= 0xff51afd7ed558ccdull;
    x ^= x >> 33;
    x *= 0xc4ceb9fe1a85ec53ull;
    x ^= x >> 33;
    return x;
}
