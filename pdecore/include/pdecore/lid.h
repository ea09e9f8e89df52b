/*
 * pdecore/lid: the surfaces round a wound on the camera's pixel grid, between the scan
 * and the measurement (pdecore/wound): filling the scan's holes, the margin's masks, the
 * coverage gate, the bed's smoothing, and the lid: the healthy skin continued across
 * the wound, which the volume is measured against.
 *
 * A measurement is these calls, in this order (firmware/src/measure.c sequences them,
 * and a microcontroller's driver can do the same with pdecore alone):
 *     pde_lid_decoded      what was decoded (before anything is filled): the gates' input
 *     pde_lid_fill_holes   small highlights and shadows (max_px, no mask)
 *     pde_lid_masks_make   the margin's masks (inside, clamping ring, the gap next to it)
 *     pde_lid_coverage     refuse a scan too little decoded inside or round the margin
 *     pde_lid_fill_holes   every hole inside the margin and its ring (within = the mask)
 *     pde_lid_shadow_bound a filled pixel in the projector's shadow: behind the shadow line
 *     pde_lid_smooth_bed   damp the bed's pixel noise
 *     pde_lid_build        the lid
 *     pde_wound_measure    the figures (max_depth_smooth_px for the robust max depth)
 *     pde_model_fit, pde_record_encode, pde_model_record_rms
 *
 * The lid (pde_lid_build):
 *  - The skin fit: one robust surface (pdecore/fit: a quartic in the pixel coordinates,
 *    Tukey-weighted, the same fit the automatic margin uses) over the decoded skin of an
 *    annulus skin_px wide beyond a gap of gap_px round the margin, on every second row
 *    (the projector's stripes run down the columns). Hand motion and a projector gamma
 *    error leave the decoded skin with an error periodic across the stripes (0.1-0.2 mm,
 *    some 15 px); a wide annulus averages over many periods where a narrow ring would
 *    sample a few phases and carry them across the wound as a bowl. The fit is used when
 *    every one of 8 sectors (by angle about the annulus' window centre) holds at least
 *    4 x 15 annulus pixels and a quarter of them decoded, and the fit kept 16 x 15
 *    samples.
 *  - The ring clamp: the lid's KNOWN samples are the ring_px ring beyond the gap
 *    (mask RING, gap OUTSIDE), set to the skin fit's value at every ring pixel, decoded
 *    or not. Without a fit (skin_px < 0, or a sector under-decoded) each ring sample is
 *    instead the value at the pixel of a least-squares plane through the valid skin
 *    samples within ring_px of it, refitted once without those off it by more than
 *    max(0.25 mm, 3 x its RMS) (a plane keeps a tilted skin unbiased where a mean would
 *    not; the rejection drops wall pixels a trace leaves in the ring).
 *  - The solve: the biharmonic (pdecore/grid) across the inside and the gap, clamped in
 *    value and slope by the ring, solved on every step-th pixel of the masks' window to
 *    a relative residual tol and interpolated back bilinearly (the lid is a smooth plate:
 *    the coarse solve loses nothing measurable and costs step^2 times less). The fine
 *    solve (every pixel, the grid's default tolerance) is used when step is 1, when the
 *    coarse problem is refused, or when a pixel has no coarse values round it.
 *  - X and Y along each pixel's ray: the scan's ray where it has a point, else the
 *    undistorted pixel centre's.
 *
 * Memory: nothing is allocated; every call takes caller memory (work, work_bytes), and a
 * size query says how much. The arrays are the caller's and outlive the calls.
 * pde_lid_fill_holes alone cannot know its need before labelling the holes: its query
 * gives the labelling's part and the call says the rest (see there).
 * Labels: PDE_WOUND_INSIDE / RING / OUTSIDE (pdecore/wound.h).
 *
 * Stack bound: 9216 bytes for any function declared here, on Cortex-M0+ and M4F: its
 * worst call chain with a margin (`make size` lists each chain; make test checks the
 * bound, scripts/stack.py).
 */
#ifndef PDECORE_LID_H
#define PDECORE_LID_H

#include "pdecore/pde.h"
#include "pdecore/camera.h"
#include "pdecore/wound.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A scan on the pixel grid: planar arrays of width * height, row-major (pixel (i, j) at
 * j * width + i), camera-frame mm; an invalid pixel is NaN in z (and x, y). The stages
 * write x, y, z and sigma where their comments say. */
typedef struct pde_lid_scan {
    pde_real *x, *y, *z;
    pde_real *sigma;          /* the depth's sd per pixel, mm; NULL: none */
    int width, height;        /* 2..16384 */
    const pde_lens *camera;   /* the camera's lens: the rays of pixels without a point */
} pde_lid_scan;

/* An inclusive pixel box; empty when x1 < x0 or y1 < y0. */
typedef struct pde_lid_box {
    int x0, y0, x1, y1;
} pde_lid_box;

/* The parameters; a zero field means its default, NULL means every default. */
typedef struct pde_lid_params {
    int ring_px;      /* the skin ring the lid is clamped on, px; 0: 4 (1..32) */
    int gap_px;       /* px between the margin and that ring (the rim: its decoding is
                         disturbed by the wound's wall, and the lid would carry that
                         across the wound); 0: 3, < 0: none; at most 32 */
    int skin_px;      /* the annulus the skin fit uses, px beyond the gap; 0: 40, < 0: no
                         fit (local planes); at most 256 */
    int step;         /* the coarse solve's step; 0: 2, 1: the fine solve only; <= 8 */
    pde_real tol;     /* the coarse solve's relative residual; 0: 1e-4 (5 W-cycles rather
                         than 8 for 1e-6, and the figures move by under 1e-4 relative) */
} pde_lid_params;

/* What was decoded: raw[k] = 1 where pixel k has a point (finite z), else 0. */
void pde_lid_decoded(const pde_lid_scan *s, uint8_t *raw);

/* ---- hole filling ---------------------------------------------------------------------- */

typedef struct pde_lid_fill_info {
    int filled;          /* pixels filled */
    int patches;         /* patches solved */
    size_t work_needed;  /* the bytes the call needs (set also on PDE_ENOSPC) */
} pde_lid_fill_info;

/* The workspace's labelling part for a width x height scan (13 bytes a pixel); the
 * solves need more, which pde_lid_fill_holes reports. 0 for a bad size. */
size_t pde_lid_fill_workspace_size(int width, int height);

/* Fills invalid patches of the scan by biharmonic inpainting of z (pdecore/grid), each
 * patch in a window of its own padded by 3 px (the solver's cost follows the unknowns'
 * bounding box), and sets x, y along the pixel's ray and sigma to twice the mean sigma
 * of the valid pixels (a fill is an interpolation, not a measurement).
 *  - within NULL: the patches of at most max_px pixels that do not touch the image's
 *    border (specular highlights, small shadows);
 *  - within a mask (width * height, PDE_WOUND_*): every invalid pixel not OUTSIDE in it,
 *    whatever the patch's size (a wall's shadow inside a deep wound, bounded by the bed
 *    and the skin at the rim); max_px is not used.
 * A filled pixel whose ray cannot be formed stays NaN. Patches are found by a flood fill
 * a row run at a time. info may be NULL.
 * Returns 0, or
 *   PDE_EINVAL  a bad scan, max_px < 1 without within;
 *   PDE_ENOSPC  work_bytes is below what this scan needs: info->work_needed says how
 *               much (found by labelling the holes, then asking the grid for each
 *               patch's solve); nothing is written to the scan then. Call again with
 *               that much: a device's steady state needs one call.
 *   a pde_grid_inpaint refusal (nothing more is filled then). */
int pde_lid_fill_holes(pde_lid_scan *s, int max_px, const uint8_t *within, void *work,
                       size_t work_bytes, pde_lid_fill_info *info);

/* ---- the shadow's bound on a filled pixel ------------------------------------------------- */

typedef struct pde_lid_shadow_info {
    int shadowed;        /* inside pixels not decoded for want of light (PDE_SL_SHADOW) */
    int deepened;        /* of them, filled shallower than their shadow line and moved onto it */
    int continued;       /* of them, lying above the lit far side continued (put halfway) */
    pde_real added_mm;   /* the sum of the depth (camera Z) added, mm */
    pde_real unseen_mm3; /* the volume between the shadow line and the continued far side
                          * over those pixels (along their rays): the range the shadowed
                          * surface can lie in */
} pde_lid_shadow_info;

/* the decoded pixels tried as occluders along each shadowed pixel's walk */
#define PDE_LID_SHADOW_OCCLUDERS 32
/* the decoded pixels beyond the shadow whose slope continues the far side (even) */
#define PDE_LID_SHADOW_FAR 8

/* A pixel the projector's light did not reach lies behind the surface as the projector
 * sees it: its point is deeper along its camera ray than where the projector ray that
 * passes a decoded point q, beyond q, crosses that ray, for some q between it and the
 * projector. The hole filling (an interpolation between the shadow's two sides) puts the
 * floor of a wall's shadow too shallow: -1.5% of the volume on host-sim's deep-crater,
 * -0.06% on bowl-plane (docs/measurements.md, "The shadow's bound"). This moves every
 * filled pixel (raw 0) inside the margin (mask PDE_WOUND_INSIDE) whose decoder status is
 * PDE_SL_SHADOW and whose filled point lies in front of its shadow line onto that line
 * (x, y along its ray): the least, over the first PDE_LID_SHADOW_OCCLUDERS decoded
 * pixels met walking from it towards the projector in the image (at most reach_px
 * steps), of the depth where the projector ray past that pixel's point crosses its ray.
 * The bound is a lower bound: a wall's cast shadow hides the floor under it, which may
 * lie as deep as the lit floor beyond the shadow continued back under the wall (a
 * vertical wall). That upper estimate: walking away from the projector, the first
 * PDE_LID_SHADOW_FAR consecutive decoded pixels (within reach_px steps), the slope
 * between their two halves' means extrapolated back to the pixel, no deeper than the
 * deepest of them. Where it lies deeper than the bound, the pixel is put halfway between
 * (the middle of what the data allow: deep-crater's volume -0.95% -> +0.1%) and
 * info->unseen_mm3 adds the volume of that range along the pixel's ray, for the caller's
 * sd (a uniform spread over the range: unseen_mm3 / sqrt(12)). On a smooth bowl the lit
 * side beyond a self-shadow continues close to the shadow line and the range is small
 * (bowl-plane: 1.8 mm3 over 646 px). A dark but lit pixel (PDE_SL_SHADOW too) would be put behind the surface by about
 * its distance to the nearest decoded pixel times the triangulation angle's cotangent.
 * raw: pde_lid_decoded's before filling; status: the decoder's per pixel (pde_sl_status);
 * rig: its projector centre is -R^T t. info may be NULL.
 * Returns 0, or PDE_EINVAL (a NULL array, a bad size, reach_px outside 1..16384). */
int pde_lid_shadow_bound(pde_lid_scan *s, const uint8_t *raw, const uint8_t *status,
                         const uint8_t *mask, const pde_rig *rig, int reach_px,
                         pde_lid_shadow_info *info);

/* ---- the margin's masks ----------------------------------------------------------------- */

typedef struct pde_lid_masks {
    uint8_t *mask;       /* caller's, width * height: pde_wound_margin_mask with ring
                            gap + ring_px (INSIDE, RING: the gap and the clamping ring) */
    uint8_t *gap;        /* caller's, width * height: the same with ring gap_px (RING: the
                            gap); all OUTSIDE when there is no gap */
    int width, height;
    /* set by pde_lid_masks_make: */
    pde_lid_box box;     /* the masks' window (the margin's vertices' box grown by gap +
                            ring + 1, clipped): every INSIDE and RING pixel lies in it */
    pde_lid_box inside;  /* the INSIDE pixels' box (empty: none) */
    pde_lid_box margin;  /* floor / ceil of the margin's vertices' box */
    int gap_px, ring_px; /* the widths used */
} pde_lid_masks;

/* Workspace for pde_lid_masks_make with this margin (0 for bad arguments). */
size_t pde_lid_masks_workspace_size(const pde_real *xy, int n, int width, int height,
                                    const pde_lid_params *p);

/* The masks of a margin (n vertices xy, image coordinates, checked by the caller with
 * pde_wound_margin_check): m->mask, m->gap, width and height set by the caller; the
 * whole arrays are written (OUTSIDE beyond the window) and the boxes set. Computed in
 * the window only, at its cost: the same labels as pde_wound_margin_mask over the image
 * (the margin is shifted by whole pixels, which is exact).
 * Returns 0, PDE_EINVAL, PDE_ENOSPC or pde_wound_margin_mask's codes. */
int pde_lid_masks_make(const pde_real *xy, int n, const pde_lid_params *p, pde_lid_masks *m,
                       void *work, size_t work_bytes);

/* ---- the coverage gate ----------------------------------------------------------------- */

enum pde_lid_short {
    PDE_LID_COVERED = 0,   /* enough decoded */
    PDE_LID_SHORT_INSIDE,  /* under half of the inside decoded */
    PDE_LID_SHORT_RING,    /* under half of the skin ring (gap and clamping ring) decoded */
    PDE_LID_SHORT_EDGE     /* under a quarter along the outline (the inside's border
                              pixels and the gap) decoded */
};

typedef struct pde_lid_coverage_info {
    int shortfall;                  /* enum pde_lid_short: the first gate that failed */
    size_t inside, inside_decoded;  /* pixels, and those decoded */
    size_t ring, ring_decoded;
    size_t edge, edge_decoded;
} pde_lid_coverage_info;

/* Judges what was decoded (raw, from pde_lid_decoded before any filling) against the
 * masks: a device asks the nurse to scan again rather than fill a scan into plausible
 * numbers. The rim is where hand motion and the wall's blur cost most pixels, so a
 * quarter decoded along it is enough when the inside and the ring hold up.
 * Returns 0, PDE_EEMPTY (info->shortfall says which gate), PDE_EINVAL. */
int pde_lid_coverage(const uint8_t *raw, const pde_lid_masks *m, pde_lid_coverage_info *info);

/* ---- the bed's smoothing --------------------------------------------------------------- */

/* Workspace for pde_lid_smooth_bed on these masks. */
size_t pde_lid_smooth_workspace_size(const pde_lid_masks *m);

/* `steps` damped biharmonic averaging steps (pde_grid_smooth, omega 0.5) on the valid
 * INSIDE pixels in the inside's box grown by 2, the skin round them held fixed; x and y
 * follow z along each pixel's ray. The update reproduces cubic surfaces exactly, so
 * the wound's shape is kept while pixel noise (which would inflate the bed's area) is
 * damped; the skin ring, whose slope the lid is clamped to, is not touched. A box
 * under 5 x 5: nothing done. Returns 0, PDE_EINVAL, PDE_ENOSPC, pde_grid_smooth's codes. */
int pde_lid_smooth_bed(pde_lid_scan *s, const pde_lid_masks *m, int steps, void *work,
                       size_t work_bytes);

/* ---- the lid ------------------------------------------------------------------------ */

typedef struct pde_lid_info {
    int ring_total;         /* clamping-ring samples */
    int ring_valid;         /* of them with a valid scan sample */
    pde_real ring_sigma_mm; /* the mean sigma of those (0 without sigma) */
    pde_real lid_sd_mm;     /* the lid's offset sd for pde_wound_input.lid_sd_mm: the
                               ring's noise averaged over its samples, taken as correlated
                               over 9 px: ring_sigma / sqrt(ring_valid / 9); on the skin
                               fit also, in quadrature, the fit's own offset error,
                               skin_scale_mm * sqrt(4 * terms / skin_samples) (the
                               samples' noise taken as correlated over 4 samples; 4 is
                               calibrated on the simulator: docs/measurements.md), and
                               lid_model_mm */
    bool skin_fit;          /* clamped on the skin fit (else on local planes) */
    pde_real skin_scale_mm; /* the fit's robust scale (0 without a fit) */
    int skin_samples;       /* samples in the fit's last solve */
    bool coarse;            /* solved on the coarse grid (else on every pixel) */
    int cycles;             /* the grid solver's cycles */
    pde_real rel_residual;  /* and its final relative residual */
    pde_real lid_model_mm;  /* the lid's model uncertainty (on the skin fit, else 0): |the
                               mean over the inside of the lid minus the skin fit continued
                               across the wound|, two lids that fit the same skin */
} pde_lid_info;

/* Workspace for pde_lid_build on these masks: always enough, the fine solve's bound
 * included (pde_grid_inpaint_workspace_bound over the masks' window). */
size_t pde_lid_workspace_size(const pde_lid_masks *m, const pde_lid_params *p);

/* Builds the lid over the masks' window: lid_x, lid_y, lid_z (width * height, the
 * caller's) are written at every pixel of m->box, NaN where the masks say OUTSIDE (the
 * caller keeps them NaN beyond the box). The scan is the filled, smoothed one; raw is
 * what was decoded before filling (the skin fit takes decoded samples only). The
 * masks and params must be those of pde_lid_masks_make. info may be NULL.
 * Returns 0, or
 *   PDE_EEMPTY  under half of the clamping ring has a valid sample (info says how many);
 *   PDE_EINVAL, PDE_ENOSPC; a pde_grid_inpaint refusal of the fine solve.
 * The lid arrays are unspecified within the box on failure. */
int pde_lid_build(const pde_lid_scan *s, const uint8_t *raw, const pde_lid_masks *m,
                  const pde_lid_params *p, pde_real *lid_x, pde_real *lid_y, pde_real *lid_z,
                  pde_lid_info *info, void *work, size_t work_bytes);

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_LID_H */
