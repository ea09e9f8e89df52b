/*
 * PDE wound templates: a Bloor-Wilson wound built from a handful of measurements (the
 * wound paper, "An Example of Wound Modelling" and "Conclusions and Future work": the
 * tailor-made model from key measurements; issue 16). From the length L, width W and
 * maximum depth D (mm) and a shape class, the builder makes the boundary conditions of
 * two patches of pdecore/bw (the bed and the lid, as pdecore/model's, margin at u = 0,
 * a point at u = 1), solves them, and gives the wound's area, volume and perimeter with
 * an uncertainty from the scatter of the template library (host-sim's seeded wounds).
 *
 * Classes:
 *   margin  PDE_TEMPLATE_ELLIPSE, or PDE_TEMPLATE_IRREGULAR with a roughness index r
 *           (0..0.4: the RMS of the margin's log-radius about its ellipse, host-sim's
 *           "irregularity"; a ruler user estimates it, 0.1 is a typical ulcer)
 *   bed     PDE_TEMPLATE_BOWL, _CRATER (steep walls, flat floor), _ABRASION (shallow,
 *           flat), _SLOPE (the deepest point off-centre)
 *   skin    flat (limb_radius_mm = 0), or a limb of that radius with the wound's
 *           length along its axis
 *
 * The construction, in the wound's frame (x along the length, y along the width, z the
 * skin's outward normal; the skin is z = 0 or the cylinder of the limb about the x axis,
 * depth h along its normal: (x, y, h) -> (x, (R - h) sin(y/R), (R - h) cos(y/R) - R)):
 *   margin   (x, y) = k (L/2 cos v, W/2 sin v) exp(e r g(v)), h = 0, where
 *            k^2 = k0 + k1 r and e are the margin class's constants and g is a fixed
 *            unit-RMS pattern of harmonics 2..7 (amplitude 1/j, phases 1.3 j radians);
 *            on a limb W/2 is replaced by the arc R asin(W / 2R) (W is the chord across,
 *            as the measured width in the margin's plane)
 *   bed      the rings at u = s, t: (x, y) = c_i m(v) + (1 - c_i) o, h = d_i D; the point
 *            at u = 1: (x, y) = o, h = D, with o = (f L/2, 0) the deepest point's offset;
 *            c_i, d_i, f are the bed class's constants
 *   lid      the same margin, rings and point at h = 0
 * So the curves' Fourier coefficients are linear in L, W and D with the class constants
 * as slopes: what tools/templatefit derives from the library's training set and writes
 * to pdecore/src/template_table.h (make check-template-table compares). Patches: N = 8
 * modes, a = 0.25, s, t = 1/3, 2/3, PDE_BW_POSITIONAL, no remainder (so a record can
 * store them: pde_model_patch_export), 64 samples per curve.
 *
 * Figures: area = the lid patch's area, bed_area the bed patch's, volume = the volume
 * enclosed by lid and bed (pde_bw_properties, lid -1, bed +1, as pdecore/model), the
 * perimeter = the length of the lid's u = 0 curve (a 256-gon). Their sd (1 sigma, same
 * units) is the library's relative scatter for the class (the table's sd_*: RMS relative
 * error of the template against the training wounds' truth) times the value, combined in
 * quadrature with the ruler's: ruler_sd_mm on each of L, W and D (relative errors
 * sigma/L, sigma/W, sigma/D; area and perimeter from L and W, volume from all three).
 *
 * Limits: the template knows the class, not the wound: its figures are those of the
 * class's typical wound with these L, W, D; the sd says how far a library wound strays.
 * Undermining and tunnels are not modelled (the bed is a graph over the skin).
 *
 * Errors: PDE_EINVAL (NULL; a class out of range; L, W outside 1..300 mm or W > L; D
 * outside 0.05..100 mm; r outside 0..0.4 or r > 0 with an ellipse; a limb radius not 0
 * and outside 10..1000 mm, or with D >= R or W > 2 R; ruler_sd_mm < 0), PDE_EDOM (a
 * value not finite), PDE_ENOSPC (work too small), and the codes of pdecore/bw. On an
 * error *out is untouched.
 *
 * Nothing is allocated and nothing kept; the workspace is the caller's
 * (pde_template_workspace_size), aligned to PDE_ALIGN.
 *
 * Stack bound: 7168 bytes for any function declared here, on Cortex-M0+ and M4F: its
 * worst call chain with a margin (`make size` lists each chain; make test checks the
 * bound, scripts/stack.py).
 */
#ifndef PDECORE_TEMPLATE_H
#define PDECORE_TEMPLATE_H

#include "pdecore/bw.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PDE_TEMPLATE_N 8          /* modes of the patches */
#define PDE_TEMPLATE_M 64         /* samples per condition curve */
#define PDE_TEMPLATE_A PDE_R(0.25)

enum pde_template_margin {
    PDE_TEMPLATE_ELLIPSE = 0,
    PDE_TEMPLATE_IRREGULAR = 1,
    PDE_TEMPLATE_MARGINS = 2
};

enum pde_template_bed {
    PDE_TEMPLATE_BOWL = 0,
    PDE_TEMPLATE_CRATER = 1,
    PDE_TEMPLATE_ABRASION = 2,
    PDE_TEMPLATE_SLOPE = 3,
    PDE_TEMPLATE_BEDS = 4
};

/* The measurements. Zero-initialised optional fields mean: flat skin, no ruler error. */
typedef struct pde_template_input {
    pde_real length_mm, width_mm, depth_mm;   /* L >= W; D the maximum depth */
    int margin;                               /* enum pde_template_margin */
    int bed;                                  /* enum pde_template_bed */
    pde_real roughness;                       /* irregular margins: 0..0.4 */
    pde_real limb_radius_mm;                  /* 0: flat skin */
    pde_real ruler_sd_mm;                     /* sd of each of L, W, D (0: exact) */
} pde_template_input;

/* A margin class's constants. */
typedef struct pde_template_margin_consts {
    pde_real k0, k1;          /* area scale: k^2 = k0 + k1 r */
    pde_real e;               /* roughness pattern's amplitude per unit r */
    pde_real sd_area;         /* relative RMS error of the area over the training set */
    pde_real sd_perimeter;    /* ... of the perimeter */
} pde_template_margin_consts;

/* A bed class's constants. */
typedef struct pde_template_bed_consts {
    pde_real ring_c[2];       /* the rings' size as fractions of the margin's (u = s, t) */
    pde_real ring_d[2];       /* their depths as fractions of D */
    pde_real offset;          /* the deepest point's offset along x, fraction of L/2 */
} pde_template_bed_consts;

/* The whole table (pdecore/src/template_table.h holds the fitted one). */
typedef struct pde_template_table {
    pde_template_margin_consts margin[PDE_TEMPLATE_MARGINS];
    pde_template_bed_consts bed[PDE_TEMPLATE_BEDS];
    pde_real sd_volume[PDE_TEMPLATE_MARGINS][PDE_TEMPLATE_BEDS]; /* relative RMS */
    int train_wounds;         /* training wounds the table was fitted on */
} pde_template_table;

/* A built template. Caller memory, filled by pde_template_build. */
typedef struct pde_template {
    pde_bw_patch bed, lid;    /* margin (u = 0) to the bed's deepest / the lid's centre
                               * point (u = 1); no remainder */
    pde_real area_mm2, area_sd_mm2;
    pde_real volume_mm3, volume_sd_mm3;
    pde_real perimeter_mm, perimeter_sd_mm;
    pde_real bed_area_mm2;
    pde_real closure;         /* pde_bw_props.closure of lid + bed (about 0) */
} pde_template;

/* The fitted table (pdecore/src/template_table.h, written by tools/templatefit). */
const pde_template_table *pde_template_table_fitted(void);

/* Bytes of workspace pde_template_build needs (the plan and the condition curves). */
size_t pde_template_workspace_size(void);

/* Builds the template of in with the table (NULL: the fitted one). Returns 0 and fills
 * *out, or the codes in the header comment. */
int pde_template_build(const pde_template_input *in, const pde_template_table *table,
                       void *work, size_t work_bytes, pde_template *out);

/* Checks an input as pde_template_build does (0, PDE_EINVAL, PDE_EDOM), for callers that
 * parse one before building. */
int pde_template_check(const pde_template_input *in);

/* Short names of the classes ("ellipse", "irregular"; "bowl", "crater", "abrasion",
 * "slope"); NULL out of range. */
const char *pde_template_margin_name(int margin);
const char *pde_template_bed_name(int bed);

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_TEMPLATE_H */
