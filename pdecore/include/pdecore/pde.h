/*
 * pdecore: the PDE geometry core of WoundScan.
 *
 * Common definitions shared by every pdecore module: the real type, status codes,
 * views over caller-owned buffers and the small copy/clear helpers that stand in for
 * <string.h> (pdecore includes freestanding headers only, see docs/pdecore.md).
 *
 * Conventions (every module follows them):
 *  - A function that can fail returns int: 0 on success, a negative PDE_E* code
 *    otherwise. On failure nothing is written to the outputs unless the function's
 *    comment says so.
 *  - pdecore never allocates. A stage that needs scratch memory takes
 *    `void *work, size_t work_bytes` and has a query
 *    `size_t pde_<module>_<what>_workspace_size(...)` returning the bytes needed (0 for
 *    invalid arguments: the stage then says why); the caller provides that many bytes
 *    (aligned to at least PDE_ALIGN), owns them, and may reuse them once the call
 *    returns unless the header says an object lives in them.
 *  - In a params struct a zero field means its default; a NULL params pointer means
 *    every default.
 *  - Internal symbols shared between a module's files are pde_<module>__<what>.
 *  - No I/O and no global state: every function is re-entrant.
 * docs/pdecore.md states these rules in full.
 *
 * Stack bound: 256 bytes for any function declared here, on Cortex-M0+ and M4F: its
 * worst call chain with a margin (`make size` lists each chain; make test checks the
 * bound, scripts/stack.py).
 */
#ifndef PDECORE_PDE_H
#define PDECORE_PDE_H

#include <stddef.h>
#include <stdint.h>
#include <stdbool.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---- the real type ------------------------------------------------------------ */

/* pde_real is float on the device targets (define PDE_REAL_FLOAT) and double on the
 * host reference build. PDE_R(x) writes a literal in pde_real without promotion. */
#ifdef PDE_REAL_FLOAT
typedef float pde_real;
#define PDE_REAL_EPS 1.1920929e-07f
#define PDE_REAL_MAX 3.40282347e+38f
#define PDE_REAL_IS_FLOAT 1
#else
typedef double pde_real;
#define PDE_REAL_EPS 2.220446049250313e-16
#define PDE_REAL_MAX 1.7976931348623157e+308
#define PDE_REAL_IS_FLOAT 0
#endif
#define PDE_R(x) ((pde_real)(x))

#define PDE_PI     PDE_R(3.14159265358979323846)
#define PDE_TWO_PI PDE_R(6.28318530717958647693)

/* ---- status codes (negative, errno-like, the littlefs convention) ---------------- */

enum pde_status {
    PDE_OK        = 0,
    PDE_EINVAL    = -22,  /* an argument is out of its documented range */
    PDE_ENOSPC    = -28,  /* the workspace or an output buffer is too small */
    PDE_EDOM      = -33,  /* NaN or infinite input */
    PDE_ERANGE    = -34,  /* a result would overflow its representation */
    PDE_ESINGULAR = -60,  /* a linear system is singular or too ill-conditioned */
    PDE_EDEGEN    = -61,  /* degenerate geometry (zero area, collinear, ...) */
    PDE_ECONV     = -62,  /* an iteration did not reach its tolerance */
    PDE_EORDER    = -63,  /* inputs arrived in an order the stage cannot take */
    PDE_EUNSUP    = -64,  /* a valid input that this stage does not handle */
    PDE_ECORRUPT  = -65,  /* encoded data failed its check (CRC, version, length) */
    PDE_EEMPTY    = -66   /* nothing to work on (no valid samples, empty region) */
};

/* A short, constant English name of a status code ("invalid argument"), for the
 * programs that print it; never NULL. */
const char *pde_strerror(int status);

/* ---- workspace alignment ------------------------------------------------------- */

/* Workspaces are carved into arrays of pde_real, int32_t and pointers; callers give
 * memory aligned to at least this many bytes (malloc's and static arrays' alignment). */
#define PDE_ALIGN 8u

/* Round a byte count up to PDE_ALIGN, for workspace arithmetic. */
static inline size_t pde_align_up(size_t n)
{
    return (n + (PDE_ALIGN - 1u)) & ~(size_t)(PDE_ALIGN - 1u);
}

/* ---- views over caller buffers ---------------------------------------------------- */

/* A 2D array of pde_real; element (x, y) is data[y * stride + x]. stride >= width. */
typedef struct pde_view {
    pde_real *data;
    int width;
    int height;
    int stride;
} pde_view;

/* A read-only view of the same layout. */
typedef struct pde_cview {
    const pde_real *data;
    int width;
    int height;
    int stride;
} pde_cview;

/* ---- small helpers in place of <string.h> ---------------------------------------- */

static inline void pde_memcpy(void *dst, const void *src, size_t n)
{
    __builtin_memcpy(dst, src, n);
}

static inline void pde_memset(void *dst, int c, size_t n)
{
    __builtin_memset(dst, c, n);
}

/* True when x is neither NaN nor infinite (works without <math.h>). */
static inline bool pde_isfinite(pde_real x)
{
    pde_real d = x - x;
    return d == d;
}

static inline pde_real pde_fabs(pde_real x) { return x < PDE_R(0) ? -x : x; }
static inline pde_real pde_fmin(pde_real a, pde_real b) { return a < b ? a : b; }
static inline pde_real pde_fmax(pde_real a, pde_real b) { return a > b ? a : b; }
static inline int pde_imin(int a, int b) { return a < b ? a : b; }
static inline int pde_imax(int a, int b) { return a > b ? a : b; }

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_PDE_H */
