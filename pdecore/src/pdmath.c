/*
 * Elementary functions for pdecore in pde_real, without a C library: range reduction
 * (Cody-Waite split constants) and short polynomials, with the degree chosen per type.
 * Where the host or the FPU has a square-root instruction it is used.
 */
#include "pdecore/pdmath.h"

#if PDE_REAL_IS_FLOAT
typedef uint32_t real_bits;
#define MANT_BITS 23
#define EXP_BIAS 127
#define EXP_MASK 0xffu
#else
typedef uint64_t real_bits;
#define MANT_BITS 52
#define EXP_BIAS 1023
#define EXP_MASK 0x7ffu
#endif

static real_bits to_bits(pde_real x)
{
    real_bits b;
    pde_memcpy(&b, &x, sizeof b);
    return b;
}

static pde_real from_bits(real_bits b)
{
    pde_real x;
    pde_memcpy(&x, &b, sizeof x);
    return x;
}

pde_real pde_nan(void)
{
#if PDE_REAL_IS_FLOAT
    return __builtin_nanf("");
#else
    return __builtin_nan("");
#endif
}

pde_real pde_inf(void)
{
#if PDE_REAL_IS_FLOAT
    return __builtin_inff();
#else
    return __builtin_inf();
#endif
}

/* 2^k for k within the normal exponent range. */
static pde_real pow2i(int k)
{
    return from_bits((real_bits)(k + EXP_BIAS) << MANT_BITS);
}

/* x * 2^k for any k that keeps the result representable (two steps near the ends). */
static pde_real scale2(pde_real x, int k)
{
    const int lim = EXP_BIAS - 1;
    while (k > lim) {
        x *= pow2i(lim);
        k -= lim;
    }
    while (k < -lim) {
        x *= pow2i(-lim);
        k += lim;
    }
    return x * pow2i(k);
}

pde_real pde_floor(pde_real x)
{
    const pde_real big = pow2i(MANT_BITS);
    if (!(pde_fabs(x) < big)) {
        return x; /* already integral, or NaN/inf */
    }
    pde_real t = (pde_real)(int64_t)x;
    return t > x ? t - PDE_R(1) : t;
}

pde_real pde_round(pde_real x)
{
    return x >= PDE_R(0) ? pde_floor(x + PDE_R(0.5)) : -pde_floor(-x + PDE_R(0.5));
}

pde_real pde_sqrt(pde_real x)
{
#if (defined(__SSE2__) || defined(__aarch64__)) && !PDE_REAL_IS_FLOAT
    return __builtin_sqrt(x);
#elif (defined(__SSE2__) || defined(__aarch64__) || defined(__ARM_FP)) && PDE_REAL_IS_FLOAT
    return __builtin_sqrtf(x);
#else
    return pde_sqrt_soft(x);
#endif
}

pde_real pde_sqrt_soft(pde_real x)
{
    if (!(x > PDE_R(0)) || !pde_isfinite(x)) {
        if (x == PDE_R(0) || x > PDE_R(0)) {
            return x; /* zero or +inf */
        }
        return pde_nan();
    }
    int k = 0;
    /* bring subnormals and huge values near 1 by an even power of two */
    while (x < PDE_R(1e-20)) {
        x *= pow2i(64);
        k -= 32;
    }
    while (x > PDE_R(1e20)) {
        x *= pow2i(-64);
        k += 32;
    }
    real_bits b = to_bits(x);
    real_bits guess = (b >> 1) + ((real_bits)EXP_BIAS << (MANT_BITS - 1));
    pde_real y = from_bits(guess);
    for (int i = 0; i < (PDE_REAL_IS_FLOAT ? 4 : 6); i++) {
        y = PDE_R(0.5) * (y + x / y);
    }
    return scale2(y, k);
}

pde_real pde_hypot(pde_real x, pde_real y)
{
    pde_real a = pde_fabs(x), b = pde_fabs(y);
    if (a == pde_inf() || b == pde_inf()) {
        return pde_inf();
    }
    if (a < b) {
        pde_real t = a;
        a = b;
        b = t;
    }
    if (a == PDE_R(0)) {
        return b + a; /* 0, or NaN passed through */
    }
    pde_real r = b / a;
    return a * pde_sqrt(PDE_R(1) + r * r);
}

pde_real pde_exp(pde_real x)
{
#if PDE_REAL_IS_FLOAT
    const pde_real hi_lim = PDE_R(88.72283), lo_lim = PDE_R(-103.97208);
    const pde_real ln2_hi = PDE_R(0.693145751953125), ln2_lo = PDE_R(1.428606765330187e-06);
    const int degree = 7;
#else
    const pde_real hi_lim = PDE_R(709.782712893384), lo_lim = PDE_R(-745.1332191019412);
    const pde_real ln2_hi = PDE_R(6.93147180369123816490e-01);
    const pde_real ln2_lo = PDE_R(1.90821492927058770002e-10);
    const int degree = 13;
#endif
    if (x != x) {
        return x;
    }
    if (x > hi_lim) {
        return pde_inf();
    }
    if (x < lo_lim) {
        return PDE_R(0);
    }
    pde_real kf = pde_round(x * PDE_R(1.44269504088896340736));
    int k = (int)kf;
    pde_real r = (x - kf * ln2_hi) - kf * ln2_lo;
    /* Taylor series of e^r, |r| <= ln2/2, by Horner from the top term */
    pde_real p = PDE_R(1);
    for (int n = degree; n >= 1; n--) {
        p = PDE_R(1) + p * r / (pde_real)n;
    }
    return scale2(p, k);
}

pde_real pde_log(pde_real x)
{
    if (x != x) {
        return x;
    }
    if (x < PDE_R(0)) {
        return pde_nan();
    }
    if (x == PDE_R(0)) {
        return -pde_inf();
    }
    if (x == pde_inf()) {
        return x;
    }
    int e = 0;
    if (x < pow2i(1 - EXP_BIAS)) {
        x *= pow2i(MANT_BITS);
        e -= MANT_BITS;
    }
    real_bits b = to_bits(x);
    e += (int)((b >> MANT_BITS) & EXP_MASK) - EXP_BIAS;
    b = (b & (((real_bits)1 << MANT_BITS) - 1u)) | ((real_bits)EXP_BIAS << MANT_BITS);
    pde_real m = from_bits(b); /* in [1, 2) */
    if (m > PDE_R(1.41421356237309504880)) {
        m *= PDE_R(0.5);
        e += 1;
    }
    pde_real s = (m - PDE_R(1)) / (m + PDE_R(1));
    pde_real z = s * s;
#if PDE_REAL_IS_FLOAT
    const int terms = 5;
    const pde_real ln2_hi = PDE_R(0.693145751953125), ln2_lo = PDE_R(1.428606765330187e-06);
#else
    const int terms = 12;
    const pde_real ln2_hi = PDE_R(6.93147180369123816490e-01);
    const pde_real ln2_lo = PDE_R(1.90821492927058770002e-10);
#endif
    pde_real p = PDE_R(0);
    for (int k = terms; k >= 1; k--) {
        p = z * (PDE_R(1) / (pde_real)(2 * k + 1) + p);
    }
    pde_real lm = PDE_R(2) * s + PDE_R(2) * s * p;
    pde_real ef = (pde_real)e;
    return ef * ln2_hi + (lm + ef * ln2_lo);
}

/* sin and cos of r, |r| <= pi/4, by their Taylor series. */
static void sincos_kernel(pde_real r, pde_real *s, pde_real *c)
{
#if PDE_REAL_IS_FLOAT
    const int terms = 5;
#else
    const int terms = 9;
#endif
    pde_real z = r * r;
    pde_real ps = PDE_R(1), pc = PDE_R(1);
    for (int k = terms; k >= 1; k--) {
        ps = PDE_R(1) - ps * z / (pde_real)((2 * k) * (2 * k + 1));
        pc = PDE_R(1) - pc * z / (pde_real)((2 * k - 1) * (2 * k));
    }
    *s = r * ps;
    *c = pc;
}

void pde_sincos(pde_real x, pde_real *s, pde_real *c)
{
    if (!pde_isfinite(x)) {
        *s = *c = pde_nan();
        return;
    }
#if PDE_REAL_IS_FLOAT
    const pde_real p1 = PDE_R(1.5707855225), p2 = PDE_R(1.0804334124e-05);
    const pde_real p3 = PDE_R(0);
#else
    const pde_real p1 = PDE_R(1.57079632673412561417e+00);
    const pde_real p2 = PDE_R(6.07710050630396597660e-11);
    const pde_real p3 = PDE_R(2.02226624879595063154e-21);
#endif
    pde_real kf = pde_round(x * PDE_R(0.63661977236758134308));
    pde_real r = ((x - kf * p1) - kf * p2) - kf * p3;
    pde_real ss, cc;
    sincos_kernel(r, &ss, &cc);
    int64_t k = (int64_t)kf;
    switch ((int)(k & 3)) {
    case 0: *s = ss; *c = cc; break;
    case 1: *s = cc; *c = -ss; break;
    case 2: *s = -ss; *c = -cc; break;
    default: *s = -cc; *c = ss; break;
    }
}

pde_real pde_sin(pde_real x)
{
    pde_real s, c;
    pde_sincos(x, &s, &c);
    return s;
}

pde_real pde_cos(pde_real x)
{
    pde_real s, c;
    pde_sincos(x, &s, &c);
    return c;
}

/* atan of 0 <= x <= 1: two argument halvings, then the Taylor series. */
static pde_real atan_unit(pde_real x)
{
#if PDE_REAL_IS_FLOAT
    const int terms = 5;
#else
    const int terms = 12;
#endif
    for (int i = 0; i < 2; i++) {
        x = x / (PDE_R(1) + pde_sqrt(PDE_R(1) + x * x));
    }
    /* atan x = x (c0 - z (c1 - z (c2 - ...))), c_k = 1/(2k+1), z = x^2 <= 0.04 */
    pde_real z = x * x;
    pde_real q = PDE_R(1) / (pde_real)(2 * terms + 1);
    for (int k = terms - 1; k >= 0; k--) {
        q = PDE_R(1) / (pde_real)(2 * k + 1) - z * q;
    }
    return PDE_R(4) * x * q;
}

pde_real pde_atan2(pde_real y, pde_real x)
{
    if (x != x || y != y) {
        return x + y;
    }
    pde_real ax = pde_fabs(x), ay = pde_fabs(y);
    pde_real a;
    if (ax == PDE_R(0) && ay == PDE_R(0)) {
        a = PDE_R(0);
    } else if (ax == pde_inf() && ay == pde_inf()) {
        a = PDE_PI / PDE_R(4);
    } else if (ay <= ax) {
        a = atan_unit(ay / ax);
    } else {
        a = PDE_PI / PDE_R(2) - atan_unit(ax / ay);
    }
    if (x < PDE_R(0)) {
        a = PDE_PI - a;
    }
    return y < PDE_R(0) ? -a : a;
}

const char *pde_strerror(int status)
{
    switch (status) {
    case PDE_OK: return "success";
    case PDE_EINVAL: return "invalid argument";
    case PDE_ENOSPC: return "workspace or output buffer too small";
    case PDE_EDOM: return "NaN or infinite input";
    case PDE_ERANGE: return "result out of range";
    case PDE_ESINGULAR: return "singular or ill-conditioned system";
    case PDE_EDEGEN: return "degenerate geometry";
    case PDE_ECONV: return "iteration did not converge";
    case PDE_EORDER: return "inputs in an unsupported order";
    case PDE_EUNSUP: return "unsupported input";
    case PDE_ECORRUPT: return "corrupt or unknown encoded data";
    case PDE_EEMPTY: return "nothing to work on";
    default: return "unknown error";
    }
}
