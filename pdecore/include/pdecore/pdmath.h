/*
 * pdecore's own elementary functions, so that pdecore needs no <math.h> (the RISC-V
 * toolchain has no C library). They work in pde_real.
 *
 * Accuracy (measured by tests/pdecore/test_pdmath.c against the host libm over the
 * ranges below): within 4 ulp in double and 2 ulp in float, except pde_sin/pde_cos,
 * whose absolute error grows like |x| * eps beyond |x| = 1e4 (Cody-Waite reduction;
 * pdecore only passes angles within a few turns).
 *
 *   pde_sqrt   x >= 0; negative or NaN gives NaN
 *   pde_exp    overflows to +inf above ~709.78 (88.72 in float), 0 below -745 (-103)
 *   pde_log    x > 0; 0 gives -inf, negative gives NaN
 *   pde_sin, pde_cos, pde_atan2 (the C library's conventions, atan2(0, 0) = 0)
 *   pde_floor, pde_round (half away from zero), pde_hypot (no undue overflow)
 *
 * Stack bound: 256 bytes for any function declared here, on Cortex-M0+ and M4F: its
 * worst call chain with a margin (`make size` lists each chain; make test checks the
 * bound, scripts/stack.py).
 */
#ifndef PDECORE_PDMATH_H
#define PDECORE_PDMATH_H

#include "pdecore/pde.h"

#ifdef __cplusplus
extern "C" {
#endif

pde_real pde_sqrt(pde_real x);
/* The portable square root (Newton), what pde_sqrt is where there is no square-root
 * instruction; public so that its test runs on every build. */
pde_real pde_sqrt_soft(pde_real x);
pde_real pde_exp(pde_real x);
pde_real pde_log(pde_real x);
pde_real pde_sin(pde_real x);
pde_real pde_cos(pde_real x);
/* Both at once: cheaper than two calls. */
void pde_sincos(pde_real x, pde_real *s, pde_real *c);
pde_real pde_atan2(pde_real y, pde_real x);
pde_real pde_floor(pde_real x);
pde_real pde_round(pde_real x);
pde_real pde_hypot(pde_real x, pde_real y);
/* NaN and +inf of pde_real, without <math.h>. */
pde_real pde_nan(void);
pde_real pde_inf(void);

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_PDMATH_H */
