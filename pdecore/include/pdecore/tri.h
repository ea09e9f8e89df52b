/*
 * Triangulation: where each camera pixel's ray meets the light of the projector column
 * the decoder found for it (pdecore/sl.h), as XYZ in camera millimetres (the capture
 * format's camera frame: +x right, +y down, +z forward), with a depth uncertainty from
 * the pattern's modulation and the geometry.
 *
 * Per calibration, pde_tri_init precomputes into the caller's workspace:
 *  - the undistorted ray of every camera pixel centre, (xn, yn, 1). Exact rays
 *    (pde_lens_undistort) on a grid of nodes every 16 px are interpolated by cubics
 *    through the 4 x 4 nodes round each 16-px cell; each cell is checked at its centre
 *    (where a cubic's error peaks) against the exact ray; a cell off by more than
 *    1e-4 px (2.5e-4 in float), or next to a node that cannot be undistorted, and the
 *    8 cells round it, are solved pixel by pixel instead (ray_fallback_px counts those
 *    pixels). In double every
 *    interpolated ray then takes one Newton step, which leaves it within 1e-9 px of the
 *    exact ray (1e-12 px measured); in float the interpolation is within 1e-3 px (2e-4
 *    px measured on the rigs of tests/pdecore/test_tri.c), less than float's own
 *    undistortion tolerance. For 1280 x 800 this takes about 3 ms in float and 10 ms in
 *    double, against 34 and 51 ms for an exact solve per pixel (make bench);
 *  - when the projector lens distorts, a column is not a plane but a ruled surface: the
 *    projector rays (a, b, 1) whose distorted image lies on column u. For every integer
 *    column the surface is tabulated as a(b), a degree-8 Chebyshev interpolant over the
 *    projector's rows (9 exact points), for pde_tri_point and for the pixels the grid
 *    path below hands back;
 *  - when the projector lens distorts, in the vector builds (SSE2, NEON; the MCUs'
 *    scalar builds solve as below), the depth table of pde_tri_points_fx and its
 *    _levels and _rows forms. Along a camera pixel's ray the undistorted projector
 *    point moves on a line, pb = m pa + q, and the decoded column u fixes pa by
 *    Dx(pa, m pa + q) = (u - cx) / fx; pa(u) is smooth and monotone along each ray and
 *    smooth across the camera's pixels. So per node of a camera grid (every 16 rows
 *    and 32 columns at fx = 1400; the step scales with fx as the ray table's) pa - xd
 *    is fitted over the projector's whole width by a Chebyshev interpolant (degree 8 in
 *    double, 7 in float, from the exact roots at its points), cut to the lowest degree
 *    whose dropped terms stay within a part of the bound at every node (on issue 11's
 *    lenses: 5 in float, 7 in double) and stored as monomials. A pixel's polynomial is
 *    cubic in its row between 4 node rows and linear along the row between 2 node
 *    columns; its depth is then the pinhole's one division with pa for the column's a,
 *    dZ/du from the polynomial's derivative. Each cell of the grid is checked at its
 *    centre against the exact root on its ray, at the 10 (9) columns where the
 *    interpolation's error peaks (both edges included); a cell off by more than 1e-4 px
 *    of column in double (5e-4 px in float), with a node whose ray or root is missing,
 *    or next to such a cell is solved as below (depth_fallback_px counts its pixels:
 *    none on the test lenses but one that folds).
 *    The bound: where the table is used, the depth is the exact intersection for a
 *    column within 1e-4 px (5e-4 px in float) of the decoded one, so it is within that
 *    times |dZ/du| of the exact depth (3e-5 mm in double and 1.5e-4 mm in float at
 *    150 mm on the example rig, where |dZ/du| = 0.3 mm/px; float's own rounding of the
 *    rays and the depth adds up to 3e-4 mm, as without the table); the pixels of the
 *    cells solved exactly are within that solve's tol_px (1e-9 px, 1e-3 px). Checked on every
 *    pixel of a 1280 x 800 camera at 100, 160 and 250 mm for two projector and three
 *    camera lenses by tests/pdecore/test_tri.c (measured: 7e-5 px in double, 4.1e-4 px
 *    in float, the most on the folding lens's cells). Memory: (W / 32 + 1) (H / 16 + 3)
 *    nodes of 9 (8) reals and a byte per 32 x 16 cell, 157 KB in double and 70 KB in
 *    float for 1280 x 800; building it adds about 1.5 ms (float) and 2.4 ms (double)
 *    to pde_tri_init. The pixels' depths take about 40% of the solve below in float
 *    (make bench, docs/results.md).
 * Without the table the grid (pde_tri_points, pde_tri_points_fx) solves a distorting
 * projector along a camera ray the undistorted projector point moves on the ray's
 * image, a straight line pb = m pa + q, so the column fixes pa by one equation in one
 * unknown, fx Dx(pa, m pa + q) + cx = u. From a guess by the radial inverse two chord
 * steps (the derivative at the guess) take it, in vectors, to within (1e-4 px)^2 x
 * |F''/F'| of the root; a pixel whose residual before the last step is above quad_px
 * (1e-4 px in double, 1e-3 in float) goes through the table and Newton until the
 * reprojected column is within tol_px (1e-9 px in double, 1e-3 in float).
 * Triangulating a point projected through both lenses recovers it to better than
 * 1e-6 mm in double (tests/pdecore/test_tri.c).
 *  - Without projector distortion a column is a plane whose coefficients are linear in
 *    the column, so the depth is one division: Z = (a t2 - t0) / (R0.d - a R2.d),
 *    a = (u - cx) / fx, d the pixel's ray, R_i the rows of projector_from_camera.
 *
 * Depth uncertainty: sigma_z = |dZ/du| sigma_u, with dZ/du from the same geometry and
 * sigma_u = floor_px + k / modulation (pde_sl_sigma_model gives k and floor_px for a
 * decoder and an input noise). It is the 1-sigma depth noise from the decoded column
 * alone (the calibration's own error is not in it).
 *
 * Every function returns 0 or a negative PDE_E* code.
 *
 * Stack bound: 4096 bytes for any function declared here, on Cortex-M0+ and M4F: its
 * worst call chain with a margin (`make size` lists each chain; make test checks the
 * bound, scripts/stack.py).
 */
#ifndef PDECORE_TRI_H
#define PDECORE_TRI_H

#include "pdecore/pde.h"
#include "pdecore/camera.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The triangulator: the caller owns it and the workspace it points into; every field is
 * private to tri.c. */
typedef struct pde_tri {
    int width, height;            /* camera */
    int proj_width, proj_height;
    pde_real R[9], t[3];          /* projector_from_camera */
    pde_lens cam, proj;
    bool pinhole;                 /* the projector lens does not distort */
    pde_real *rays;               /* width * height xn, then as many yn (NaN: no ray) */
    pde_real *cols;               /* 9 per projector column: a(b), Chebyshev in s */
    pde_real bm, bh, ibh;         /* s = (b - bm) / bh */
    pde_real ifx;                 /* 1 / projector fx */
    pde_real tol_px, quad_px;     /* Newton: converged; one last step suffices */
    int max_iter;
    /* read-only diagnostic: camera pixels whose ray pde_tri_init solved one by one
     * because their cell of the node grid could not be interpolated (0 for a camera
     * whose distortion is smooth over the image, as every real lens is) */
    size_t ray_fallback_px;
    /* a distorting projector's depth table (vector builds): per node of a camera grid
     * every dstep px, the coefficients of pa(u); dcell: 1 where a cell holds its bound */
    pde_real *dtab;
    uint8_t *dcell;
    int dstep, dnx, dny, ddeg;
    pde_real dxm, dixh;           /* s = (xd - dxm) * dixh, xd = (u - cx) / fx */
    /* read-only diagnostic: camera pixels in cells of the depth table that missed their
     * bound and are solved exactly (0 for the test lenses but the folding one) */
    size_t depth_fallback_px;
} pde_tri;

/* Workspace bytes for a rig, or 0 when pde_rig_check refuses it (pde_tri_init then
 * returns its code). */
size_t pde_tri_workspace_size(const pde_rig *rig);

/* Precomputes rays, column surfaces and the depth table for a rig (4-12 ms for 1280 x 800). work:
 * work_bytes bytes aligned to PDE_ALIGN, owned by the caller while t is used.
 * Returns 0; the codes of pde_rig_check; PDE_ENOSPC when work_bytes is too small;
 * PDE_ECONV when the projector's distortion cannot be inverted over its image. Camera
 * pixels whose distortion cannot be inverted get no ray (their points are invalid). */
int pde_tri_init(pde_tri *t, const pde_rig *rig, void *work, size_t work_bytes);

/* One point, exactly: the camera image point (cu, cv) (pixels, any sub-pixel position)
 * lit by projector column u (projector px). Writes X[3] (camera mm) and, when not
 * NULL, dZ/du (mm per projector px). Returns 0; PDE_EDOM for non-finite input;
 * PDE_ECONV when the camera point cannot be undistorted or the depth does not converge;
 * PDE_EDEGEN when the ray is parallel to the column or the point is behind the camera
 * or the projector. */
int pde_tri_point(const pde_tri *t, pde_real cu, pde_real cv, pde_real u, pde_real X[3],
                  pde_real *dzdu);

/* The organised point grid from the fixed-point decoder's output (pde_sl_fx_finish):
 * x_q16 (width * height, PDE_SL_X_INVALID where invalid) and modulation (DN; may be
 * NULL: sigma_u = floor_px). Writes X, Y, Z (mm; each may be NULL except Z) and
 * sigma_z (mm; may be NULL), width * height each, row-major; NaN where the decoder
 * found nothing or the intersection fails. *valid (may be NULL): the count of points
 * written. Returns 0, or PDE_EINVAL for a NULL x_q16 or Z. */
int pde_tri_points_fx(const pde_tri *t, const int32_t *x_q16, const uint16_t *modulation,
                      pde_real k, pde_real floor_px, pde_real *X, pde_real *Y, pde_real *Z,
                      pde_real *sigma_z, size_t *valid);

/* pde_tri_points_fx with the decoder's per-pixel Gray level (pde_sl_fx_finish_levels;
 * may be NULL): where level[i] = j > 0, x is the centre of a block of 2^j columns and
 * sigma_u = 2^j / sqrt(12) px replaces floor_px + k / modulation. Returns 0, or
 * PDE_EINVAL for a NULL x_q16 or Z or a level above 15. */
int pde_tri_points_fx_levels(const pde_tri *t, const int32_t *x_q16, const uint16_t *modulation,
                             const uint8_t *level, pde_real k, pde_real floor_px, pde_real *X,
                             pde_real *Y, pde_real *Z, pde_real *sigma_z, size_t *valid);

/* pde_tri_points_fx_levels for camera rows y0..y1-1 only (0 <= y0 <= y1 <= height):
 * the inputs and outputs are the whole-image arrays, of which only those rows are read
 * and written; *valid counts the band's points. Bands of rows give the whole grid's
 * bits, so threads may triangulate disjoint bands of one grid at the same time (the
 * firmware's pool does). Returns as pde_tri_points_fx_levels, and PDE_EINVAL for rows
 * out of range. */
int pde_tri_points_fx_rows(const pde_tri *t, int y0, int y1, const int32_t *x_q16,
                           const uint16_t *modulation, const uint8_t *level, pde_real k,
                           pde_real floor_px, pde_real *X, pde_real *Y, pde_real *Z,
                           pde_real *sigma_z, size_t *valid);

/* The same from the pde_real decoder's output (pde_sl_finish): x NaN where invalid. */
int pde_tri_points(const pde_tri *t, const pde_real *x, const pde_real *modulation,
                   pde_real k, pde_real floor_px, pde_real *X, pde_real *Y, pde_real *Z,
                   pde_real *sigma_z, size_t *valid);

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_TRI_H */
