/*
 * Private to pdecore/wound: the pieces margin, metrics and the automatic margin share
 * (polygon preparation, the exact coverage engine, surface access, small 3x3 algebra).
 * Not installed; names carry the pde_wound__ prefix.
 */
#ifndef PDECORE_WOUND_INTERNAL_H
#define PDECORE_WOUND_INTERNAL_H

#include "pdecore/wound.h"
#include "pdecore/linalg.h"
#include "pdecore/pdmath.h"

/* ---- surface access ------------------------------------------------------------------ */

static inline size_t pde_wound__off(const pde_wound_surface *s, int i, int j)
{
    return (size_t)j * (size_t)s->row_stride + (size_t)i * (size_t)s->pixel_stride;
}

/* Loads pixel (i, j) into p[3]; true when it is valid (finite, z > 0). */
static inline bool pde_wound__get(const pde_wound_surface *s, int i, int j, pde_real p[3])
{
    size_t o = pde_wound__off(s, i, j);
    p[0] = s->x[o];
    p[1] = s->y[o];
    p[2] = s->z[o];
    return pde_isfinite(p[0]) && pde_isfinite(p[1]) && pde_isfinite(p[2]) && p[2] > PDE_R(0);
}

/* Checks a surface's fields (pointers, sizes, strides). 0 or PDE_EINVAL. */
int pde_wound__surface_check(const pde_wound_surface *s);

/* ---- polygons --------------------------------------------------------------------------- */

/* Copies the n vertices of xy into out (2 n reals), dropping consecutive repeats
 * (cyclically), in positive orientation (shoelace area > 0 in image coordinates).
 * Sets *m (vertices kept) and *area (px^2, > 0 unless degenerate). Checks finiteness
 * only. Returns 0, PDE_EINVAL (NULL, n < 3 or m < 3), PDE_EDOM. */
int pde_wound__prepare(const pde_real *xy, int n, pde_real *out, int *m, pde_real *area);

/* Signed shoelace area of a polygon (px^2), computed about its first vertex. */
pde_real pde_wound__signed_area(const pde_real *xy, int n);

/* Exact area of the polygon (m vertices, orientation sign `sgn` = +1 or -1 of its
 * shoelace area) inside each triangle of one row of cells: the cells are
 * [X0 + c, X0 + c + 1] x [Y, Y + 1], c = 0..ncells-1, split as in wound.h into A
 * (s >= t) and B (s <= t) with s = x - X0 - c, t = y - Y. Writes areaA[c], areaB[c]
 * (px^2, each in [0, 0.5] up to rounding). scratch: 2 (ncells + 1) reals. */
void pde_wound__cover_row(const pde_real *xy, int m, pde_real sgn, pde_real X0, pde_real Y,
                          int ncells, pde_real *areaA, pde_real *areaB, pde_real *scratch);

/* Inside flags of the nodes (X0 + c, Y), c = 0..nnodes-1, on one row: wind[c] != 0
 * when the node is inside (crossing number with the half-open rule). */
void pde_wound__wind_row(const pde_real *xy, int m, pde_real X0, pde_real Y, int nnodes,
                         int *wind);

/* Walks the polygon's edges (all n vertices, skipping zero-length edges) and calls
 * emit(ctx, x, y) for each vertex and for every crossing of a line x = k, y = k or
 * x - y = k (k integer) in order along the polygon. Returns the number of points. */
typedef int (*pde_wound__emit_fn)(void *ctx, pde_real x, pde_real y);
int pde_wound__walk(const pde_real *xy, int n, pde_wound__emit_fn emit, void *ctx, int *count);

/* Lifts image point (x, y) by barycentric interpolation on the surface's triangle mesh.
 * false when a sample of the triangle is invalid. Optional nrm: the facet's unit
 * normal, oriented towards the camera. */
bool pde_wound__lift(const pde_wound_surface *s, pde_real x, pde_real y, pde_real p[3],
                     pde_real nrm[3]);

/* ---- small algebra ---------------------------------------------------------------------- */

static inline pde_real pde_wound__dot3(const pde_real a[3], const pde_real b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline void pde_wound__cross3(const pde_real a[3], const pde_real b[3], pde_real c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

static inline pde_real pde_wound__norm3(const pde_real a[3])
{
    return pde_sqrt(pde_wound__dot3(a, a));
}

/* The 3x3 symmetric eigensolver is pdecore/linalg's (pde_linalg_sym3_eig). */

/* Workspace carving: takes `bytes` from *p (aligned to PDE_ALIGN), NULL when exhausted.
 * With base NULL only counts (the size query). */
typedef struct pde_wound__arena {
    unsigned char *base;
    size_t used, size;
} pde_wound__arena;

static inline void *pde_wound__take(pde_wound__arena *a, size_t bytes)
{
    size_t n = pde_align_up(bytes);
    void *p = NULL;
    if (a->base != NULL) {
        if (a->used + n > a->size) {
            a->used = a->size + 1u;
            return NULL;
        }
        p = a->base + a->used;
    }
    a->used += n;
    return p;
}

#endif /* PDECORE_WOUND_INTERNAL_H */
