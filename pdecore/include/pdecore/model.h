/*
 * pdecore/model: the PDE model of a measured wound (the wound paper, section 3.2): two
 * Bloor-Wilson patches (pdecore/bw) on the same margin, the bed fitted by least squares
 * to the measured bed and the lid to the lid's samples, with the area, enclosed volume
 * and mass they give, and the coefficients a compact record stores.
 *
 * -------------------------------------------------------------------------------
 * The construction (every step is stated here, so the figures mean one thing)
 *
 * Frame. The axis e3 is the unit vector area of the margin, S = 1/2 sum p_k x p_{k+1}:
 * by Stokes' theorem S equals the integral of the normal over any surface the margin
 * bounds, so e3 is the lid's area-weighted mean normal over the wound, computed from the
 * margin alone. Its sign puts it towards params.axis_hint (default: towards the origin,
 * the camera; so e3 points out of the skin). e1 is the major axis of the margin
 * projected on the plane normal to e3 (of its area's second moments; the sign towards
 * the camera's +x), e2 = e3 x e1. Local coordinates of a point p are (xi, eta, h) =
 * ((p - o) . e1, (p - o) . e2, (p - o) . e3) with o the centre's foot (below), and the
 * normalised in-plane coordinates (xi', eta') = (ka xi, kb eta), ka kb = 1, make the
 * margin's inertia ellipse a circle: an elliptical margin is then a single Fourier mode.
 *
 * Centre. A point c of the plane (xi, eta), chosen by params.centre:
 *  - PDE_MODEL_CENTRE_AREA (default): the area centroid of the margin projected on the
 *    plane: from the margin alone, so the same margin gives the same parameterisation
 *    at every visit (on the test wounds it gave the smallest RMS but on an off-centre
 *    pocket, where DEEPEST did better);
 *  - PDE_MODEL_CENTRE_VOLUME: the centroid of the wound's volume as seen along the
 *    axis, the bed samples weighted by their depth below the margin's mean height (the
 *    deepest point of a bowl, the middle of a flat floor, where the deepest pixel is
 *    wherever the noise puts it); the area centroid when there is no depth;
 *  - PDE_MODEL_CENTRE_DEEPEST: the mean position of the bed samples deeper than 90% of
 *    the largest depth.
 * The margin must be star-shaped about c seen along the axis: it must wind once round c
 * and no ray from c may cross it more than 10% of its radius away from the resampled
 * margin below (a traced outline's zig-zag of a few tenths of a mm passes; a crescent
 * does not). When it is not about the chosen centre, the area centroid is tried; when
 * not about that either, PDE_EUNSUP.
 * o is c at the margin's mean height.
 *
 * Boundary curves, parameterised consistently (docs/design.md): v is the polar angle about
 * the centre in the normalised coordinates (from e1 towards e2: the eccentric anomaly of
 * the margin's inertia ellipse), the same on every curve. The margin (u = 0) is
 * resampled on the rays at v_j = 2 pi j / margin_samples: the radius R_j keeps the area
 * the polygon sweeps in the bin |v - v_j| < pi / margin_samples (R_j^2 = 2 area / bin,
 * normalised coordinates), so the resampled margin encloses the polygon's own area and
 * a zig-zag is averaged rather than enveloped; its height is the polygon's at the
 * crossing nearest R_j. It enters the model as its Fourier series truncated at N modes
 * (direct DFT of those samples): both patches share exactly these coefficients, so lid
 * + bed is a closed surface. The centre (u = 1) is a point, the degenerate curve. The two interior
 * rings (u = s, t) sit at fixed fractions of the way from the margin to the centre, not
 * on iso-depth contours (which are not closed on a sloping or flat-bottomed wound): a
 * sample at normalised radius r from c in direction v, where the margin is at R(v), has
 * the fraction f = r / R(v) (the same in real coordinates: a homothety about c) and the
 * parameter u solving
 *     rho(u) = 1 - (1 - k) u - k u^2 = f,     k in {0, 1/2, 1} (params.radial),
 * rho being the fraction of the margin's radius left at u. k = 0 is linear (a bowl whose
 * depth falls linearly to the margin is then a quadratic in u); k = 1 is rho = 1 - u^2,
 * which turns the square-root profile of walls steep at the margin (a half-ellipsoid)
 * into an analytic one. The ring at u = s is 1 - rho(s) of the way in. With
 * params.radial_fixed false (the default) k is chosen by a trial fit at N = 6 on every 4th fit
 * sample: the k of the smallest axial RMS.
 *
 * Fit. Mode n of the patch is linear in the four curves' mode-n Fourier coefficients
 * through pde_bw_cardinal (tabulated at 129 nodes in u, cubic Hermite between). With
 * the margin known, the unknowns are the rings' coefficients (3-vectors, modes 0..N,
 * cosine and sine) and the centre point: 3 + 4N columns, the same for x, y and z. They
 * minimise sum w_p |X(u_p, v_p) - p|^2 over the fit samples (w_p = 1 / sigma_p^2, or 1;
 * fit_points of them, evenly spread over the valid samples), solved by the
 * column-equilibrated normal equations (LU, pde_linalg; condition numbers 1.8 to 11 on
 * the test wounds) for every N in n_min..n_max from one pass (columns ordered by mode, so
 * N's system is the leading block). The fitted in-plane part of X(u, v) maps the
 * parameters nearly as the construction above; at the chosen N the parameters are
 * corrected once by inverting it exactly (Newton on the fitted in-plane map, per
 * sample) and the height refitted with the in-plane part fixed, so that the fit's
 * residual is the distance along the axis between each sample and the model surface.
 *
 * Mode choice: for each N the RMS of the axial residuals at the fit samples (at the
 * construction's parameters), and the RMS distance of the margin's samples from its
 * N-mode series. The chosen N is the smallest whose bed RMS is within (1 + rms_rel) of
 * the smallest or at most rms_abs_mm, and whose margin is within margin_tol_mm; failing
 * that, the largest N solved. The lid
 * patch takes the same N (its margin must be the bed's) and is fitted the same way (no
 * parameter correction: it moved the figures by under 3e-5 relative) to
 * max(1024, fit_points / 4) lid samples.
 *
 * Reconstruction RMS (pde_model_rms, what pde_model_fit reports over rms_points bed
 * samples, evenly spread and half a stride off the fit's): the RMS over bed samples of
 * the distance along the axis between the sample and the patch surface, i.e.
 * h(point) - h(model point with the same (xi, eta)), found by Newton on the patch's
 * in-plane map; the frame is taken from the patch itself (axis: the vector area of its
 * u = 0 curve; centre: its mode-0 value at u = 1), so a patch rebuilt from stored
 * coefficients is checked exactly like the fitted one. Samples beyond the patch's margin
 * (its N-mode series may cut a corner of the measured one) are left out and counted.
 * Axial, not nearest-surface: on a wall of slope q the nearest-surface distance is the
 * axial one / sqrt(1 + q^2).
 *
 * Figures from the model: area = the lid patch's area (the wound's area, inside the
 * margin), bed_area = the bed patch's, volume = the signed volume enclosed by lid + bed
 * (pde_bw_properties: divergence theorem, lid oriented -1, bed +1: X_u x X_v points
 * away from the camera on both), so a raised part counts negative here, unlike the
 * grid's volume (which reports it apart); mass = density x volume and, through the
 * solid mapping of the wound paper (pde_bw_solid_map, pde_bw_solid_mass), solid_mass.
 *
 * Coefficients for a record (pdecore/record's layout): a patch of N modes is
 * PDE_MODEL_COEFS(N) = 12 + 24 N reals, mm, camera frame:
 *     mode 0:      c_0, c_1, c_2, c_3           (the cubic of pdecore/bw; c_0 is a
 *                                               position, the others are not:
 *                                               PDE_MODEL_ORIGIN_MASK)
 *     mode n >= 1: a_n1..a_n4, b_n1..b_n4       (cos nv, sin nv)
 * each as x, y, z; pde_bw_patch.coef without mode 0's zero sine rows. Rebuild with
 * pde_model_patch_import(a, N, coef); a, s, t and PDE_BW_POSITIONAL are the record's
 * other per-patch fields (a alone is needed to rebuild).
 *
 * Inputs are caller memory, only read. Samples (bed, lid) with a non-finite coordinate
 * are invalid pixels and are skipped (the pipeline marks them with NaN); a non-finite
 * margin vertex or parameter is PDE_EDOM. Nothing is allocated and nothing kept: the
 * workspace comes from the caller (pde_model_workspace_size).
 *
 * Errors: PDE_EINVAL (NULL, parameters out of range, K < 3, a sample layout that does
 * not fit, a sigma <= 0), PDE_EDOM (NaN or Inf in the margin, a parameter, a sigma),
 * PDE_ENOSPC (work too small), PDE_EDEGEN (the margin encloses no area: under 1e-4 of
 * the disc of its perimeter), PDE_EUNSUP (the margin is not star-shaped about the
 * centre nor about its area centroid), PDE_EEMPTY (too few valid bed or lid samples
 * inside the margin: fewer than max(32, 4 (3 + 4 n_min)), 44 with the defaults),
 * PDE_ESINGULAR (no N in the range gives a solvable fit: the samples do not cover the
 * wound), and the codes of pdecore/bw. On an error *model is untouched.
 *
 * Cost (host, one core, docs/pdecore-model.md): about 10 ms of CPU for a wound of 34k bed
 * pixels with the defaults (the fit on 2048, the RMS on 4096 samples, the solid map
 * 8 x 32 x 4: 9.5 ms wall at N = 2, 14.6 at N = 4); the RMS over every sample costs
 * 0.4 us a sample.
 *
 * Stack bound: 12544 bytes for any function declared here, on Cortex-M0+ and M4F: its
 * worst call chain with a margin (`make size` lists each chain; make test checks the
 * bound, scripts/stack.py).
 */
#ifndef PDECORE_MODEL_H
#define PDECORE_MODEL_H

#include "pdecore/bw.h"

#ifdef __cplusplus
extern "C" {
#endif

/* reals of one patch's coefficients in the record layout, N modes */
#define PDE_MODEL_COEFS(N) (12 + 24 * (N))
/* mode 0's coefficient c_0 is a position (the record may store it from an origin) */
#define PDE_MODEL_ORIGIN_MASK 1u
/* nodes of the cardinal and profile tables in u */
#define PDE_MODEL_TABLE_NODES 129

enum pde_model_centre {
    PDE_MODEL_CENTRE_AREA = 0,     /* the default */
    PDE_MODEL_CENTRE_VOLUME = 1,
    PDE_MODEL_CENTRE_DEEPEST = 2
};

/* A set of 3D samples (mm): a list of points, or an organised grid (the camera's pixel
 * grid) with an optional mask. Sample (i, j), 0 <= i < width, 0 <= j < height, is
 * (x[o], y[o], z[o]) with o = j * row_stride + i * pixel_stride; a list of n points is
 * width n, height 1. A sample is used when its mask byte (mask[j * mask_stride + i],
 * mask NULL: every sample) is >= mask_min (0 counts as 1; pdecore/wound's
 * PDE_WOUND_INSIDE = 2 with mask_min 2 selects the pixels inside the margin) and its
 * three coordinates are finite. sigma (NULL: none) is one standard deviation per sample
 * (mm, > 0; sigma[j * sigma_stride + i]): the fit weights it 1 / sigma^2. To spare
 * scanning a whole image, point x, y, z, mask and sigma at the margin's bounding box.
 * The memory is the caller's and is only read. */
typedef struct pde_model_cloud {
    const pde_real *x, *y, *z;
    int width, height;            /* 1..2^24 each, width * height <= 2^28 */
    int row_stride, pixel_stride; /* elements; any sign-free layout */
    const uint8_t *mask;
    int mask_stride;
    uint8_t mask_min;
    const pde_real *sigma;
    int sigma_stride;
} pde_model_cloud;

/* A list of n points stored x0 y0 z0 x1 y1 z1 ... */
static inline pde_model_cloud pde_model_cloud_list(const pde_real *xyz, int n)
{
    pde_model_cloud c = {xyz, xyz + 1, xyz + 2, n, 1, 3 * n, 3, NULL, 0, 0, NULL, 0};
    return c;
}

/* An organised grid of interleaved XYZ, rows of 3 * width reals, with a mask (may be
 * NULL) of width bytes per row selecting mask[.] >= mask_min. */
static inline pde_model_cloud pde_model_cloud_grid(const pde_real *xyz, int width,
                                                   int height, const uint8_t *mask,
                                                   uint8_t mask_min)
{
    pde_model_cloud c = {xyz, xyz + 1, xyz + 2, width, height, 3 * width, 3,
                         mask, width, mask_min, NULL, 0};
    return c;
}

/* Parameters. A zero field means its default (in brackets); a NULL pointer means every
 * default. Start from `pde_model_params p = {0};` and set what differs. */
typedef struct pde_model_params {
    int n_min, n_max;        /* modes tried, 1 <= n_min <= n_max <= 16 [2, 10] */
    pde_real a;              /* smoothing parameter, > 0, a * n_max <= 10 [0.25: where
                              * rho'(0) = 0 the fitted map bulges out of the margin by
                              * under 0.05 um at N = 2, 0.4 um at a = 0.5] */
    pde_real s, t;           /* interior rings' u, 0 < s < t < 1 [1/3, 2/3] */
    pde_real radial;         /* k of the radial profile rho(u), 0..1, when radial_fixed */
    bool radial_fixed;       /* [false: k chosen among 0, 1/2, 1 by a trial fit] */
    pde_real rms_rel;        /* mode choice: within (1 + rms_rel) of the best [0.05] */
    pde_real rms_abs_mm;     /* ... or at most this RMS, mm [0.01: a tenth of the
                              * scanner's noise]; < 0: off */
    pde_real margin_tol_mm;  /* ... and the margin's N-mode series within this RMS of
                              * its samples, mm, > 0 [0.05] */
    int fit_points;          /* most bed samples in the fit, evenly spread over the
                              * valid ones in storage order, 64..2^20 [2048]; the
                              * workspace holds them. The lid takes max(1024, 1/4 of it) */
    int rms_points;          /* most bed samples in the reported RMS, evenly spread and
                              * offset from the fit's by half a stride [4096]; < 0: all */
    int centre;              /* enum pde_model_centre [AREA] */
    int margin_samples;      /* rays resampling the margin, 32..1024, >= 4 n_max + 4
                              * [256] */
    pde_real axis_hint[3];   /* the side e3 points to [zero: towards the origin] */
    pde_real density_g_cm3;  /* > 0 [1.05, soft tissue] */
    /* the solid map's grid (pde_bw_solid_map: even, nv >= 4) [8, 32, 4: within 2e-4 of
     * density x volume on the test wounds, 1.4e-5 at 16, 64, 8]; solid_nu < 0 skips it */
    int solid_nu, solid_nv, solid_nw;
    int quad_nq, quad_nv;    /* area / volume quadrature: Gauss-Legendre points in u
                              * (pde_bw_area) [16] and trapezoid points in v [4N + 8] */
} pde_model_params;

/* The fitted model. Caller memory, filled by pde_model_fit. */
typedef struct pde_model {
    pde_bw_patch bed;        /* margin (u = 0) to centre point (u = 1), camera frame */
    pde_bw_patch lid;        /* the same margin to the lid's centre point */
    int N;                   /* modes chosen */
    pde_real a, s, t, radial;/* as used (conditions: PDE_BW_POSITIONAL; radial the k
                              * chosen) */
    /* The condition curves, camera frame, mm, as Fourier coefficients (modes 0..N):
     * curve[k][n][0] the cosine and [1] the sine coefficient (0 for n = 0) of
     * k = 0 the margin, 1, 2 the bed's rings at u = s, t, 3, 4 the lid's. */
    pde_real curve[5][PDE_BW_MAX_N + 1][2][3];
    pde_real bed_centre[3], lid_centre[3];   /* the points at u = 1 */
    pde_real origin[3];      /* o: the centre at the margin's mean height */
    pde_real axis[3], e1[3], e2[3];          /* the frame (unit, right-handed) */
    pde_real ka, kb;         /* the normalised coordinates (ka xi, kb eta), ka kb = 1 */

    /* fit */
    pde_real rms_mm;         /* reconstruction RMS (pde_model_rms over rms_points) */
    pde_real max_abs_mm;     /* largest |axial distance| among those */
    pde_real lid_rms_mm;     /* the same for the lid patch and the lid samples */
    pde_real margin_rms_mm;  /* RMS distance of the resampled margin from its N-mode
                              * series (what the truncation moves the margin) */
    /* axial RMS at the fit points for each N tried (before the parameter correction);
     * -1 where N was not tried or not solvable */
    pde_real fit_rms_mm[PDE_BW_MAX_N + 1];
    pde_real margin_trunc_mm[PDE_BW_MAX_N + 1]; /* margin_rms_mm for each N tried */
    pde_real fit_cond;       /* 1-norm condition number of the equilibrated normal
                              * equations at N */
    int bed_samples;         /* valid bed samples (in the mask, finite) */
    int fit_samples;         /* of which used in the fit */
    int rms_samples;         /* ... and in rms_mm */
    int outside_samples;     /* fit samples outside the margin (left out) */
    int lid_samples;         /* valid lid samples */
    int centre_used;         /* enum pde_model_centre actually used */

    /* figures from the model */
    pde_real area_mm2;       /* lid patch area (inside the margin) */
    pde_real bed_area_mm2;   /* bed patch area */
    pde_real volume_mm3;     /* enclosed by lid + bed (signed, see above) */
    pde_real closure;        /* pde_bw_props.closure of lid + bed (0 when closed) */
    pde_real density_g_cm3;
    pde_real mass_g;         /* density x volume_mm3 / 1000 */
    pde_real solid_mass_g;   /* rho * triple integral of det J, signed like the volume
                              * (0 when skipped or when the volume is zero) */
    pde_real solid_fold;     /* pde_bw_solid_mass's fold figure (0: no fold) */
} pde_model;

/* Sets *p to the zero struct, i.e. every default (kept for callers that spell it). */
void pde_model_params_default(pde_model_params *p);

/* Bytes of workspace pde_model_fit needs with these parameters (NULL: defaults);
 * independent of the number of samples and margin vertices (it holds fit_points
 * gathered samples). 0 for invalid parameters. With the defaults: 467 KB (double),
 * 234 KB (float). */
size_t pde_model_workspace_size(const pde_model_params *p);

/* Fits the model of a wound. margin: K >= 3 vertices x, y, z (mm, camera frame), a
 * closed polyline on the lid in either orientation (no repeated closing vertex needed).
 * bed: the measured bed, lid: the lid's samples (e.g. both the pipeline's XYZ grids over
 * the margin's bounding box, with the inside mask). p: NULL for the defaults.
 * Returns 0 and fills *model, or the codes in the header comment. */
int pde_model_fit(const pde_real *margin, int K, const pde_model_cloud *bed,
                  const pde_model_cloud *lid, const pde_model_params *p, void *work,
                  size_t work_bytes, pde_model *model);

/* The wound's mass through the solid mapping alone, for a patch pair (e.g. rebuilt from
 * a record): pde_bw_solid_map on an nu x nv x nw grid then pde_bw_solid_mass with
 * density_g_cm3 / 1000 g / mm^3, signed like the enclosed volume (negative for a bed in
 * front of its lid; 0 for no volume). fold may be NULL. Workspace:
 * pde_model_solid_workspace_size. Returns 0 or the codes of pdecore/bw (PDE_EINVAL,
 * PDE_ENOSPC, ...). */
size_t pde_model_solid_workspace_size(int nu, int nv, int nw);
int pde_model_solid_mass(const pde_bw_patch *lid, const pde_bw_patch *bed, int nu, int nv,
                         int nw, pde_real density_g_cm3, void *work, size_t work_bytes,
                         pde_real *mass_g, pde_real *fold);

/* ---- coefficients for a record ----------------------------------------------------- */

/* Writes the patch's coefficients in the record layout: PDE_MODEL_COEFS(patch->N) reals
 * into coef (cap reals). The remainder, if any, is not stored (model patches have
 * none). Returns 0, PDE_EINVAL (NULL, bad patch), PDE_ENOSPC (cap too small). */
int pde_model_patch_export(const pde_bw_patch *patch, pde_real *coef, int cap);

/* Rebuilds a patch from coefficients in the record layout (PDE_MODEL_COEFS(N) reals)
 * with smoothing a, through pde_bw_patch_from_coef. Returns its codes. */
int pde_model_patch_import(pde_bw_patch *patch, pde_real a, int N, const pde_real *coef);

/* ---- reconstruction RMS ------------------------------------------------------------ */

typedef struct pde_model_rms_info {
    pde_real rms_mm;         /* RMS axial distance, sample minus surface */
    pde_real mean_mm;        /* mean signed axial distance (+: the sample on the side
                              * the axis points to, the camera's for a fitted patch) */
    pde_real max_abs_mm;     /* largest |distance| */
    int samples;             /* samples compared */
    int outside;             /* valid samples outside the patch's margin (skipped) */
    int unconverged;         /* samples where Newton stopped above tolerance (counted
                              * with their last estimate) */
} pde_model_rms_info;

/* Bytes of workspace pde_model_rms needs for a patch of N modes (0: N out of range). */
size_t pde_model_rms_workspace_size(int N);

/* The RMS distance along the axis between a patch ending in a point at u = 1 (a wound
 * bed or lid, fitted or rebuilt) and a sample set, over at most max_points (>= 0) valid
 * samples evenly spread in storage order, half a stride off the fit's pick (0: all). The axis and centre come from the
 * patch (see the header comment). Returns 0, PDE_EINVAL (NULL, bad patch, a patch whose
 * margin has no area), PDE_ENOSPC, PDE_EDOM (a sigma NaN: sigma is not used here but
 * must be valid), PDE_EEMPTY (no sample inside the patch's margin). */
int pde_model_rms(const pde_bw_patch *patch, const pde_model_cloud *cloud, int max_points,
                  void *work, size_t work_bytes, pde_model_rms_info *out);

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_MODEL_H */
