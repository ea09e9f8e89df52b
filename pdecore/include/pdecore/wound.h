/*
 * pdecore/wound: the wound's margin and its measurements (docs/measurements.md), from
 * surfaces sampled on the camera's pixel grid.
 *
 * Inputs are organised grids: for every camera pixel (column i, row j, centre at image
 * point (i, j)) a 3D point in the camera frame (mm; +x right, +y down, +z forward). Two
 * such grids meet here: the bed (the decoded, filled surface) and the lid (the skin
 * continued across the wound, computed elsewhere by pdecore/grid). The margin is a closed
 * polygon in image coordinates. Everything is computed on one surface model, stated
 * once here so that every figure means the same thing:
 *
 *   The grid's cells [i, i+1] x [j, j+1] between four pixel centres are split along
 *   the diagonal (i, j)-(i+1, j+1) into two triangles, A = {(i,j), (i+1,j), (i+1,j+1)}
 *   and B = {(i,j), (i+1,j+1), (i,j+1)}. Each surface is the piecewise-linear
 *   interpolant of its samples on these triangles (a triangle mesh), and an image point
 *   is lifted onto a surface by the barycentric interpolation of its triangle.
 *
 *   Coverage: a triangle crossed by the margin counts for the exact fraction of its
 *   image-plane area inside the margin polygon (polygon/triangle clipping done exactly
 *   by Green's theorem, not by sampling).
 *
 *   Volume: along camera rays. Each pixel k carries a ray (x_k, y_k, 1) = (X/Z, Y/Z, 1)
 *   of its bed sample; the lid's depth on that ray is taken from the lid's tangent plane
 *   at its pixel-k sample (equal to the lid's Z when the lid sample lies on the ray, as
 *   when the lid is inpainted as depth). The segment of every ray between lid and bed,
 *   integrated over the triangle's image, is exactly the difference of the two cones
 *   from the camera centre to the bed facet and to the lid facet:
 *       V = z_A z_B z_C det(r_A, r_B, r_C) / 6   per facet (r = ray, z = depth),
 *   which is the divergence theorem over the closed lid + bed surface with the origin at
 *   the camera (the ray-ruled side walls carry no flux). A facet's 1/z is affine over
 *   its image, so where bed and lid cross inside a triangle the crossing line is found
 *   exactly and the deep (bed behind the lid) and raised (bed in front of the lid) parts
 *   are integrated separately. No depth x area anywhere.
 *
 * Memory: every function takes caller memory only; pde_wound_workspace_size() and the
 * other *_workspace_size queries say how much. Nothing is kept between calls.
 *
 * Stack bound: 2560 bytes for any function declared here, on Cortex-M0+ and M4F: its
 * worst call chain with a margin (`make size` lists each chain; make test checks the
 * bound, scripts/stack.py).
 */
#ifndef PDECORE_WOUND_H
#define PDECORE_WOUND_H

#include "pdecore/pde.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- surfaces on the pixel grid ----------------------------------------------------- */

/* A surface sampled on the camera's pixel grid: the 3D point of pixel (i, j), in mm in
 * the camera frame, is (x[o], y[o], z[o]) with o = j * row_stride + i * pixel_stride.
 * Planar storage: three arrays, pixel_stride 1. Interleaved XYZ: x = p, y = p + 1,
 * z = p + 2, pixel_stride 3, row_stride 3 * width (or more).
 * A pixel is valid when its three coordinates are finite and z > 0; mark an invalid
 * pixel with NaN. The memory is the caller's and is only read. */
typedef struct pde_wound_surface {
    const pde_real *x, *y, *z;
    int width, height;      /* pixels, 2..16384 */
    int row_stride;         /* elements from pixel (i, j) to (i, j + 1) */
    int pixel_stride;       /* elements from pixel (i, j) to (i + 1, j), >= 1 */
} pde_wound_surface;

/* A surface over interleaved XYZ (3 reals per pixel, rows of 3 * width reals). */
static inline pde_wound_surface pde_wound_surface_xyz(const pde_real *xyz, int width, int height)
{
    pde_wound_surface s = {xyz, xyz + 1, xyz + 2, width, height, 3 * width, 3};
    return s;
}

/* ---- the margin polygon ------------------------------------------------------------- */

/* A margin is n >= 3 vertices (x0, y0, x1, y1, ...) in image coordinates, listed in
 * either orientation, closed implicitly (no repeated closing vertex needed; consecutive
 * repeated vertices are ignored). It must be simple and lie where the grid can be
 * interpolated: 0 <= x <= width - 1, 0 <= y <= height - 1 (the outermost half pixel of
 * the image has no neighbour to interpolate with).
 *
 * Checks a margin. Returns 0, or
 *   PDE_EINVAL  n < 3 after dropping repeated vertices, or a NULL pointer;
 *   PDE_EDOM    a coordinate is NaN or infinite (*where = that vertex);
 *   PDE_ERANGE  a vertex leaves the image as above (*where = that vertex);
 *   PDE_EDEGEN  two edges intersect or touch, an edge doubles back on its
 *               predecessor, or the enclosed area is zero (*where = the first edge of
 *               the pair; edge k runs from vertex k to vertex k + 1).
 * where may be NULL; it is set to -1 when no vertex or edge is to blame.
 * Cost: O(n^2) segment tests with a bounding-box reject (a few ms at n = 2000). */
int pde_wound_margin_check(const pde_real *xy, int n, int width, int height, int *where);

/* Number of points of the lifted margin: the n vertices plus every point where an edge
 * crosses a cell edge or a cell diagonal (the lifted margin is exactly the polygon's
 * image on the lid mesh, a 3D polyline with a vertex at every crossing). Returns 0 and
 * sets *count, or PDE_EINVAL / PDE_EDOM. Does not check simplicity. */
int pde_wound_margin_lift_count(const pde_real *xy, int n, int *count);

/* Lifts the margin onto a surface (normally the lid): xyz[3k..3k+2] is the k-th point
 * of the lifted margin in the polygon's own order, starting at vertex 0; px (optional,
 * may be NULL) gets its image coordinates, 2 per point. cap is the capacity of xyz (and
 * px) in points. Returns 0 and *count, or
 *   PDE_ENOSPC  cap < the count (*count = the count needed, nothing else written);
 *   PDE_EEMPTY  a point falls in a triangle with an invalid sample of the surface
 *               (a capture with no valid data along the outline);
 *   PDE_ERANGE  a vertex leaves the image; PDE_EINVAL, PDE_EDOM as above. */
int pde_wound_margin_lift(const pde_wound_surface *surf, const pde_real *xy, int n,
                          pde_real *xyz, pde_real *px, int cap, int *count);

/* Exact coverage of pixel squares by a polygon: out(i, j) = the fraction of the pixel
 * square of pixel (x0 + i, y0 + j) (the unit square centred at that pixel's centre)
 * that lies inside the polygon, in [0, 1], for the out->width x out->height pixels of
 * the window. The polygon may be non-convex, in either orientation, and may extend
 * beyond the window. Work: pde_wound_coverage_workspace_size(out->width) bytes.
 * Returns 0, PDE_EINVAL (n < 3, bad view), PDE_EDOM, PDE_ENOSPC (work too small). */
size_t pde_wound_coverage_workspace_size(int window_width);
int pde_wound_coverage(const pde_real *xy, int n, int x0, int y0, pde_view *out,
                       void *work, size_t work_bytes);

/* Pixel labels for the lid's interpolation (pdecore/grid): mask[j * stride + i] is
 *   PDE_WOUND_INSIDE (2) where pixel (i, j)'s centre is inside the margin,
 *   PDE_WOUND_RING   (1) where it is not but lies within `ring` pixels (Chebyshev
 *                        distance) of an inside pixel: the skin samples to clamp on,
 *   PDE_WOUND_OUTSIDE (0) elsewhere,
 * for the whole width x height image. Work: pde_wound_mask_workspace_size(width).
 * Returns 0, PDE_EINVAL (ring < 0 or > 64, bad size), PDE_EDOM, PDE_ENOSPC. */
enum { PDE_WOUND_OUTSIDE = 0, PDE_WOUND_RING = 1, PDE_WOUND_INSIDE = 2 };
size_t pde_wound_mask_workspace_size(int width);
int pde_wound_margin_mask(const pde_real *xy, int n, int ring, uint8_t *mask, int width,
                          int height, int stride, void *work, size_t work_bytes);

/* ---- measurement -------------------------------------------------------------------- */

typedef struct pde_wound_input {
    /* The measured surface (decoded, triangulated, holes filled). Triangles with an
     * invalid bed sample are left out of bed_area and of the volume; see
     * min_valid_fraction. */
    pde_wound_surface bed;
    /* Optional (data NULL for none): one standard deviation of each bed pixel's depth Z
     * in mm, the error lying along the pixel's ray. Same width and height as bed. */
    pde_cview bed_sigma;
    /* The lid over the same pixels. It must be valid on every triangle the margin
     * covers or crosses (the wound and one ring of pixels round it). */
    pde_wound_surface lid;
    /* The margin polygon (see pde_wound_margin_check). */
    const pde_real *margin_xy;
    int margin_n;
    /* One standard deviation of the margin's position along its normal on the lid,
     * mm (0: not counted). A clinician's trace: about 0.2 mm. */
    pde_real margin_sd_mm;
    /* One standard deviation of the lid's offset along its normal, mm, taken as fully
     * correlated over the wound (the lid comes from the skin ring: about the ring's
     * noise / sqrt(ring samples / correlation area)); 0: not counted. */
    pde_real lid_sd_mm;
    /* The effective number of pixels over which bed depth errors are correlated (a
     * smoothed bed: about the smoothing kernel's area). Variances of sums are scaled by
     * it; values below 1 (0 included) mean 1, independent pixels. */
    pde_real noise_corr_px;
    /* The measurement is refused (PDE_EEMPTY) when the lid-area-weighted fraction of the
     * margin's inside with a valid bed is below this; 0 means 0.5. Where the bed is
     * missing above it, the volume and bed area are scaled up by the missing fraction
     * (mean-depth fill) and the filled part's volume is added to volume_sd. */
    pde_real min_valid_fraction;
    /* The max depth's averaging (0: none, the single largest distance; 1..16). The
     * largest single-pixel distance is the largest noise sample near the bottom as much
     * as the bottom itself (+0.45 mm on a 2.2 mm wound at 0.3 mm tremor), so a device
     * averages: with r > 0 the depth along the lid's normal, n . (B - L) per inside pixel
     * (n from the lid's central differences), is averaged over the valid inside pixels
     * by two passes of a (2 r + 1)-pixel running mean in rows and then columns, and the
     * largest average is the max depth (r = 4: about a Gaussian of 3.7 px, 0.4 mm at
     * 150 mm, which lowers a rounded bottom's maximum by well under 0.05 mm). Its sd is
     * then that of the average: the pixels' sigma through the window's weights (two
     * triangles of 4 r + 1 taps, renormalised over the valid pixels), times
     * noise_corr_px, with the lid term. */
    int max_depth_smooth_px;
    /* The length along the margin (mm on the lid) over which the trace's position errors
     * are correlated. 0: the whole margin, a uniform offset of margin_sd_mm (the bound).
     * With a length l below the perimeter P, the margin terms of the areas, volumes and
     * perimeter are scaled by sqrt(l / P) (the errors of P / l independent stretches add
     * in quadrature) and length and width get sqrt(2) margin_sd_mm (their two ends
     * independent) instead of 2 margin_sd_mm. */
    pde_real margin_corr_mm;
} pde_wound_input;

/* ---- the figures ---------------------------------------------------------------------- */

/* The figures of docs/measurements.md, mm, mm^2, mm^3: the one struct that a measurement
 * (pde_wound_metrics), a report, a capture's truth and the simulator's truth all hold,
 * in the order of the key table below. A figure that is not known is NaN. */
typedef struct pde_metrics {
    pde_real area_mm2;            /* lid area inside the margin */
    pde_real projected_area_mm2;  /* the lifted margin projected onto its LS plane */
    pde_real bed_area_mm2;        /* bed (3D) area inside the margin */
    pde_real volume_mm3;          /* between lid and bed, where the bed is behind the lid */
    pde_real raised_volume_mm3;   /* where the bed is in front of the lid */
    pde_real max_depth_mm;        /* largest bed-to-lid distance along the lid's normal
                                   * (pde_wound_input.max_depth_smooth_px: of the depth
                                   * averaged over a small window) */
    pde_real mean_depth_mm;       /* volume / area */
    pde_real perimeter_mm;        /* 3D length of the lifted margin */
    pde_real length_mm;           /* largest distance between two margin points */
    pde_real width_mm;            /* largest extent perpendicular to the length, in the
                                   * margin's least-squares plane */
    pde_real lxw_mm2;             /* length x width (ruler) */
    pde_real ellipse_area_mm2;    /* pi / 4 x length x width */
    pde_real kundin_volume_mm3;   /* 0.327 x length x width x max depth */
} pde_metrics;

/* The key table: figure i (0 <= i < PDE_METRIC_COUNT, the struct's order) is named
 * pde_metric_keys[i] in JSON (docs/measurements.md, docs/capture-format.md) and has the
 * unit pde_metric_units[i] ("mm2", "mm3", "mm"). The first PDE_METRIC_GEOMETRIC are
 * what a surface and a margin define (a simulator's truth gives them); the ruler
 * figures after them derive from length, width and max depth. */
enum pde_metric {
    PDE_METRIC_AREA, PDE_METRIC_PROJECTED_AREA, PDE_METRIC_BED_AREA, PDE_METRIC_VOLUME,
    PDE_METRIC_RAISED_VOLUME, PDE_METRIC_MAX_DEPTH, PDE_METRIC_MEAN_DEPTH,
    PDE_METRIC_PERIMETER, PDE_METRIC_LENGTH, PDE_METRIC_WIDTH,
    PDE_METRIC_LXW, PDE_METRIC_ELLIPSE_AREA, PDE_METRIC_KUNDIN_VOLUME,
    PDE_METRIC_COUNT,
    PDE_METRIC_GEOMETRIC = PDE_METRIC_LXW
};
extern const char *const pde_metric_keys[PDE_METRIC_COUNT];
extern const char *const pde_metric_units[PDE_METRIC_COUNT];

/* Figure i of m (NULL for i out of range), and its value (NaN then). */
pde_real *pde_metric_at(pde_metrics *m, int i);
pde_real pde_metric_get(const pde_metrics *m, int i);

/* Every figure NaN. */
void pde_metrics_clear(pde_metrics *m);

/* Fills the derived figures from the others: mean depth (volume / area, 0 for no area)
 * and the ruler figures (pde_wound_ruler). */
void pde_metrics_derive(pde_metrics *m);

/* ---- measurement results ---------------------------------------------------------------- */

/* A measurement: the figures, their uncertainties and what they came from. */
typedef struct pde_wound_metrics {
    pde_metrics value;

    /* One standard deviation of each figure. Margin terms are margin_sd_mm times the
     * figure's derivative with respect to a uniform normal offset of the margin (area: the
     * perimeter; volume: the integral of the bed's depth along the margin; perimeter:
     * 2 pi, exact for a convex margin; length, width: 2). Noise terms are the per-pixel
     * sigma propagated through the figure's exact gradient (times noise_corr_px; the max
     * depth: through the window's weights when it is averaged), and the lid term is
     * lid_sd_mm times the figure's derivative with respect to a lid offset. The terms are
     * added in quadrature. The shape of the lid's error (beyond an offset) is not
     * modelled. The ruler figures' sd: 0 (not estimated). */
    pde_metrics sd;

    /* What the figures came from. */
    pde_real valid_fraction;      /* lid-area-weighted fraction of the inside with a valid bed */
    pde_real coverage_px;         /* image-plane area inside the margin, px^2 */
    pde_real plane_point[3];      /* the margin's least-squares plane (arc-length weighted): */
    pde_real plane_normal[3];     /* a point on it and its unit normal, towards the camera */
    pde_real length_ends[6];      /* the two margin points that give length_mm */
    pde_real deepest_px[2];       /* image point of the bed's deepest point */
    pde_real deepest_xyz[3];      /* that bed point */
    pde_real margin_depth_mm;     /* mean bed depth along the margin (0 for a clean trace) */
    int margin_points;            /* points of the lifted margin */
} pde_wound_metrics;

/* The workspace bytes pde_wound_measure needs for this input (they depend on the
 * margin's extent and its crossings, and on max_depth_smooth_px); 0 when the input is
 * refused (pde_wound_measure then says why: the margin's codes, or PDE_EINVAL for a
 * missing surface or a size mismatch between bed, lid and sigma). */
size_t pde_wound_workspace_size(const pde_wound_input *in);

/* Measures the wound. Returns 0 and fills *m, or
 *   the margin's codes (EINVAL, EDOM, ERANGE, EDEGEN) as pde_wound_margin_check;
 *   PDE_EEMPTY  the lid is invalid on a triangle the margin covers or crosses, or the
 *               bed is valid on less than min_valid_fraction of the inside;
 *   PDE_ENOSPC  work_bytes is below pde_wound_workspace_size;
 *   PDE_EDEGEN  the lifted margin or the covered lid area is degenerate (zero).
 * Nothing is written to *m on failure.
 * Cost: O(n x rows of the margin) + O(pixels in the margin's bounding box) + O(P^2)
 * worst case for the length over P lifted points (pruned, near O(P log P) in practice). */
int pde_wound_measure(const pde_wound_input *in, void *work, size_t work_bytes,
                      pde_wound_metrics *m);

/* The ruler figures from length, width and max depth (what pde_wound_measure fills in,
 * for a simulator's truth to use the same definition): out[0] = L x W,
 * out[1] = pi / 4 x L x W, out[2] = 0.327 x L x W x D. */
void pde_wound_ruler(pde_real length_mm, pde_real width_mm, pde_real max_depth_mm,
                     pde_real out[3]);

/* ---- automatic margin from an aim point --------------------------------------------- */

typedef struct pde_wound_auto_params {
    /* The aim point (image coordinates), normally the capture's aim_px. */
    pde_real aim_x, aim_y;
    /* Half-size of the square search window centred on the aim point, px (the wound
     * must lie within it, with skin round it); 0 means 160, range 8..2048. */
    int window_half_px;
    /* A region is a wound when it holds pixels more than depth_mm under the skin
     * estimate (0 means 0.3 mm, raised to 5 x the skin fit's robust residual scale when
     * that is larger)... */
    pde_real depth_mm;
    /* ...and its margin is traced where the depth under the skin is trace_mm (0 means
     * 0.1 mm, raised to 3 x the skin's robust scale, at most depth_mm): the margin is
     * where the bed leaves the skin, not where it is already deep... */
    pde_real trace_mm;
    /* ...or when its reflectance (the white frame, shading removed by the skin fit)
     * differs from the skin's by more than reflectance_log in |ln(ratio)| (0 means 0.2,
     * raised to 5 x the skin's robust scale of ln(reflectance) when larger). */
    pde_real reflectance_log;
    /* Degree of the skin's height polynomial over its robust plane: 2 (default, 0) or
     * up to 4 for strongly curved limbs in a large window. */
    int skin_degree;
} pde_wound_auto_params;

/* Why an automatic proposal failed (or PDE_WOUND_AUTO_OK). */
enum pde_wound_auto_reason {
    PDE_WOUND_AUTO_OK = 0,
    PDE_WOUND_AUTO_OUTSIDE,      /* aim point outside the image (PDE_ERANGE) */
    PDE_WOUND_AUTO_NOT_ON_SKIN,  /* no valid surface at the aim point, too few valid
                                  * samples round it, or no smooth skin there (PDE_EEMPTY) */
    PDE_WOUND_AUTO_NO_REGION,    /* skin found, but the aim point is not in a region below
                                  * it or of other reflectance (PDE_EDEGEN) */
    PDE_WOUND_AUTO_OPEN,         /* the region reaches the window's edge: the wound is
                                  * larger than the window or not surrounded by skin
                                  * (PDE_ERANGE) */
    PDE_WOUND_AUTO_TOO_MANY      /* the contour has more vertices than fit (PDE_ENOSPC) */
};

typedef struct pde_wound_auto_info {
    int reason;                  /* enum pde_wound_auto_reason */
    pde_real skin_scale_mm;      /* robust scale of the skin's height residuals */
    pde_real reflectance_scale;  /* robust scale of the skin's ln(reflectance) residuals
                                  * (0 without a white frame) */
    pde_real depth_threshold_mm; /* the thresholds used: detection, trace */
    pde_real trace_depth_mm;
    pde_real reflectance_threshold;
    int skin_samples;            /* samples in the final skin fit */
} pde_wound_auto_info;

/* A short English description of a reason ("aim point is not on skin"); never NULL. */
const char *pde_wound_auto_reason_str(int reason);

/* Workspace bytes for pde_wound_auto_margin with these parameters (grows with the
 * window, about 5 reals per window pixel; NULL: the defaults); 0 for parameters out of
 * range. */
size_t pde_wound_auto_workspace_size(const pde_wound_auto_params *p);

/* Proposes a margin from the aim point: the connected region round it that lies below
 * a robust skin estimate or differs in reflectance, traced to sub-pixel accuracy.
 *   surf   the bed surface (as for pde_wound_measure);
 *   white  optional (NULL or data NULL): the white-reference frame, linear intensity
 *          with the black level removed, same size as surf (non-positive = invalid);
 *   xy     output polygon, 2 reals per vertex, room for cap vertices; *n_out vertices.
 * A contour that holds fewer than 4 pixels at the detection levels (depth_mm or
 * reflectance_log) is no region.
 * The skin is a robust (Tukey-weighted) fit of a height polynomial over the skin's
 * plane, first to an annulus of the window (half to full size) and then refitted to the
 * whole window outside the first region. The indicator max(depth / depth_thr,
 * |ln reflectance ratio| / refl_thr) - 1, clamped to [-1, 1], is smoothed (5x5
 * binomial, normalised over valid pixels) and its zero contour round the aim point
 * (started from the strongest node within 2 px of it) traced by marching squares
 * (bilinear crossing points, saddles decided by the cell centre), which is the outer
 * boundary of the region: holes inside it (highlights) do not count.
 * Returns 0, or PDE_ERANGE, PDE_EEMPTY, PDE_EDEGEN, PDE_ENOSPC as the reasons above
 * (info->reason says which; *n_out = the vertices needed on PDE_ENOSPC), PDE_EINVAL.
 * info may be NULL. */
int pde_wound_auto_margin(const pde_wound_surface *surf, const pde_cview *white,
                          const pde_wound_auto_params *p, pde_real *xy, int cap, int *n_out,
                          pde_wound_auto_info *info, void *work, size_t work_bytes);

/* ---- the trace against the detected edge ---------------------------------------------- */

/* How a clinician's trace lies against a detected edge (pde_wound_auto_margin's). */
typedef struct pde_wound_trace_info {
    pde_real mean_mm;       /* arc-length-weighted mean signed offset: + where the trace lies
                             * outside the edge polygon (on skin), - inside it (in the wound) */
    pde_real rms_mm;        /* its root mean square */
    pde_real max_mm;        /* the largest |offset| */
    pde_real off_fraction;  /* the fraction of the trace's length (by its vertices' share)
                             * farther than tol_mm from the edge */
    pde_real mm_per_px;     /* the surface's mean grid step at the trace, mm */
    int moved;              /* vertices farther than tol_mm (the ones `pulled` moves) */
} pde_wound_trace_info;

/* The offset of every trace vertex from the edge polygon: its image distance to the
 * nearest point of the edge (the polygon's boundary), times the surface's local grid
 * step in mm (its length between the pixels 4 to either side of the nearest pixel where
 * they are valid, within 3 px, across and down, averaged and divided by 8: over 8 px the
 * samples' noise hardly lengthens it; the trace's mean step where there is none), signed
 * + outside the edge polygon and - inside it (even-odd rule).
 *   surf       the surface the trace was drawn on (the bed), for the scale only;
 *   trace, n   the outline (n >= 3 vertices, as pde_wound_margin_check);
 *   edge, ne   the detected edge (ne >= 3);
 *   tol_mm     the edge's own uncertainty (>= 0): offsets within it are not counted as
 *              off the edge;
 *   offset_mm  optional (NULL or n reals): each vertex's signed offset;
 *   pulled     optional (NULL or 2 n reals): the trace pulled onto the edge, each vertex
 *              moved towards its nearest edge point by the part of its offset beyond
 *              tol_mm (vertices within tol_mm are copied). It is not checked: the
 *              caller checks it (pde_wound_margin_check) before measuring with it.
 * Returns 0 and *info, or PDE_EINVAL (NULL, n or ne < 3, tol_mm negative or NaN, a bad
 * surface), PDE_EDOM (a coordinate not finite), PDE_EEMPTY (no valid surface near any
 * vertex), PDE_EDEGEN (the trace has no length). Needs no workspace.
 * Cost: O(n x ne) segment distances (0.1 s at n = 1000, ne = 8000 on a desktop core). */
int pde_wound_trace_offsets(const pde_wound_surface *surf, const pde_real *trace, int n,
                            const pde_real *edge, int ne, pde_real tol_mm, pde_real *offset_mm,
                            pde_real *pulled, pde_wound_trace_info *info);

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_WOUND_H */
