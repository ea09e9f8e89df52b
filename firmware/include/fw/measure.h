/*
 * The wound measurement after a scan: fill small holes, take the margin (the
 * clinician's outline or a proposal from the aim point; the proposal fits the skin with
 * a quartic over its 720 px window, which a heel's dome needs), build the lid, measure
 * (pdecore/wound), fit the PDE model (pdecore/model) and encode the record
 * (pdecore/record). The result fills a fw_report (fw/report.h).
 *
 * Every computation is pdecore's (docs/pdecore-lid.md gives the sequence as pdecore
 * calls): pde_lid_fill_holes, the margin, pde_lid_masks_make, pde_lid_coverage, the fill
 * within the margin, pde_lid_smooth_bed, pde_lid_shadow_bound, pde_lid_build,
 * pde_wound_measure (again for the inward excursions), pde_model_fit,
 * pde_record_encode and pde_record_bed_rms. This file sequences them, takes each stage's
 * workspace from the context (fw/ctx.h: no allocation in a steady state) and words their
 * refusals.
 *
 * The lid (pdecore/lid.h): one robust surface (pdecore/fit: a quartic in the pixel
 * coordinates, Tukey-weighted) is fitted to the decoded skin of an annulus skin_px wide
 * beyond a gap of gap_px round the margin; its values clamp the biharmonic on the
 * ring_px ring, so undecoded ring pixels and the stripe-periodic decoding error of a
 * moving hand do not tilt the lid. When a sector of the annulus is under a quarter
 * decoded, each ring sample comes from a local plane through the skin round it instead.
 * The biharmonic is solved on every lid_step-th pixel of the wound's window and
 * interpolated back.
 *
 * Max depth: the depth along the lid's normal, averaged over about 0.4 mm (two 9-px
 * running means in rows and columns over the valid inside pixels), at its largest:
 * pde_wound_input.max_depth_smooth_px = 4, whose sd is the average's. The deepest single
 * noisy pixel is the largest noise sample near the bottom as much as the bottom (+21% on
 * a 2.2 mm wound at level 3); on a rounded bottom the average lowers the maximum by well
 * under 0.05 mm.
 *
 * The outline's check (docs/measurements.md, "The outline's uncertainty"): a clinician's
 * outline is compared with the edge the scan shows (pde_wound_auto_margin from the aim
 * point, pde_wound_trace_offsets); where it strays beyond edge_tol_mm the outline pulled
 * onto the edge is measured too (the bed kept and put back) and every figure's change
 * goes into its sd in quadrature. Over 5% in area or volume: refused, FW_EOFFEDGE; over
 * 1%, or more than 2 mm off anywhere: a warning, and the edge is proposed
 * (fw_measurement.proposed, the report's margin.proposed). Not checked (a warning says
 * so) when no wound is found round the aim point or the skin is too rough for the edge
 * to be traced within 0.3 mm of depth of the rim.
 *
 * The trace's inward excursions: where a clinician's trace runs inside the detected edge
 * it cuts the wound's wall off, and where it runs outside it adds skin, which holds no
 * volume, so a trace's random wander loses volume on average (bowl-plane's steep wall,
 * a 0.2 mm RMS trace: -0.22% with the true bed and lid, 3.6 sd). The outline with every
 * vertex inside the edge moved onto its nearest edge point is measured over the same bed
 * and lid (pde_wound_measure alone) and the volume it gains is added
 * (fw_measurement.inward_mm3); the area, perimeter and the rest stay the trace's (a
 * wander moves them both ways). With the true outline the edge lies about 0.07 mm
 * outside it, on skin, and the gain is under 0.05%.
 *
 * Shadows: the fill within the margin interpolates across a wall's shadow from the rim to
 * the lit floor, which puts the shadowed floor too shallow (deep-crater: -1.5% of the
 * volume, bowl-plane -0.06%). Every filled inside pixel the decoder found without light
 * (PDE_SL_SHADOW) is then moved behind its shadow line (pde_lid_shadow_bound, the
 * decoded points within FW_MEASURE_SHADOW_REACH_PX towards the projector): where the
 * projector's light would have reached a point as shallow as the fill, the fill is wrong.
 * Where the lit floor beyond the shadow, continued back under it, lies deeper still, the
 * pixel is put halfway and the volume's sd gets that range's volume / sqrt(12) in
 * quadrature (fw_measurement.shadow_unseen_mm3: the floor under a wall that no light
 * reached; deep-crater 254 mm3, bowl-plane 1.8). fw_measurement.shadow_px and
 * shadow_deepened_px count the pixels (docs/measurements.md, "The shadow's bound").
 * Not for a temporal set (fw_scan.faint_is_shadow): its decoder marks SHADOW also where
 * the light is there but too faint for the cue to unwrap the next period (pdecore/sl.h),
 * and moving those lit pixels behind the surface gave volumes 20-80% too large on
 * seqtable's still (level 2) captures of fine-cue, wb-fine-cue, fine-cue4 and tri-freq.
 *
 * Image motion (fw_scan.motion_px, the capture's own estimate between the first and the
 * last pattern-free images, fw/framecheck.h): the frames do not all see the wound where
 * the outline and the mean pose put it, so the area's sd gets FW_MEASURE_MOTION_AREA and
 * the volume's FW_MEASURE_MOTION_VOLUME of the figure per px of that motion, in
 * quadrature. The factors are measured, not derived: the fault matrix's image shift of
 * 0.1 px a frame (1.5 px over the sequence) moved the area by -0.6% and the volume by
 * -1.3%, a drift of 1 mm/s (2.4 px) the volume by -0.2%, hand tremor of 0.3 mm RMS
 * (1.1 px) by +0.3% (docs/results.md, "Reliability: the fault matrix"). A still capture
 * (under 0.2 px) gets no motion term.
 *
 * Refusals (the caller prints err and exits 1): under half the lit image, of the inside
 * or of the skin ring round it decoded, or under a quarter along the outline ("scan
 * again"), no outline and no --auto-margin, an outline off the wound's edge (above), an
 * outline that crosses itself or leaves the image, no valid data along the outline, an
 * aim point not on skin, under half of the inside with a valid bed.
 */
#ifndef WOUNDSCAN_FW_MEASURE_H
#define WOUNDSCAN_FW_MEASURE_H

#include <stdbool.h>
#include <stdint.h>

#include "fw/report.h"
#include "fw/scan.h"
#include "hal/capture.h"

/* how far (camera px) a shadowed pixel's walk towards the projector looks for the
 * decoded points that cast its shadow (pde_lid_shadow_bound; above, "Shadows") */
#define FW_MEASURE_SHADOW_REACH_PX 256

/* the sd's motion terms: relative sd per px of image motion (above) */
#define FW_MEASURE_MOTION_AREA 0.002
#define FW_MEASURE_MOTION_VOLUME 0.005

typedef struct fw_measure_opts {
    const double *outline;   /* x0, y0, x1, y1, ... image coordinates; NULL: the capture's */
    int outline_n;
    bool auto_margin;        /* ignore any outline and propose one from the aim point */
    double density_g_cm3;    /* 0: 1.05 */
    double margin_sd_mm;     /* the trace's positional sd for the uncertainties; < 0: 0.2 */
    double margin_corr_mm;   /* the length along the margin over which the trace's errors
                                are correlated (pde_wound_input); 0: 0.5, < 0: the whole
                                margin (a uniform offset) */
    bool no_edge_check;      /* do not check the outline against the edge the scan shows */
    double edge_tol_mm;      /* the detected edge's own uncertainty: offsets within it do not
                                count as off the edge; 0: 0.6 */
    int ring_px;             /* width of the skin ring the lid is clamped on; 0: 4 */
    int gap_px;              /* pixels between the margin and that ring (the rim, left
                                to the lid's interpolation); 0: 3, < 0: none */
    int skin_px;             /* width of the skin annulus beyond the gap that the ring's
                                clamping values are fitted on (one robust smooth surface);
                                0: 40, < 0: no fit, each ring sample from a local
                                plane through the skin round it */
    int max_hole_px;         /* invalid patches up to this size are filled; 0: 2500 */
    int smooth_steps;        /* damped biharmonic smoothing steps over the wound's window
                                before measuring; 0: 8, < 0: none */
    int lid_step;            /* the lid is solved on every lid_step-th pixel of its window
                                and interpolated back bilinearly; 1: on every pixel (the
                                fine solve); 0: 2 */
} fw_measure_opts;

typedef struct fw_measurement {
    fw_report report;
    int width, height;
    pde_real *lid_X, *lid_Y, *lid_Z;   /* width * height, NaN off the lid */
    uint8_t *mask;                     /* PDE_WOUND_INSIDE / RING / OUTSIDE per pixel */
    double *margin;                    /* the margin used, 2 per vertex */
    int margin_n;
    double *proposed;                  /* the detected edge proposed instead, 2 per vertex */
    int proposed_n;                    /* (NULL, 0: the outline keeps to the edge) */
    bool has_aim;
    double aim[2];
    int filled_px;                     /* invalid pixels filled before measuring */
    int shadow_px;                     /* of the inside's filled pixels, those in the
                                          projector's shadow (PDE_SL_SHADOW) */
    int shadow_deepened_px;            /* of them, moved behind their shadow line */
    double shadow_unseen_mm3;          /* the range of the shadowed floor's volume (above) */
    double inward_mm3;                 /* the wall volume the trace's inward excursions cut
                                          off, added to the volume (above) */
    uint8_t record[1024];
    size_t record_bytes;
    /* in-process stage times, ms */
    double t_fill, t_margin, t_lid, t_metrics, t_model, t_record;
    bool borrowed;                     /* lid_*, mask and margin belong to a context (fw_measure_in) */
} fw_measurement;

fw_measure_opts fw_measure_defaults(void);

/* Measures a scan. meta gives the annotations (outline_px, aim_px) and the capture
 * name; scan is modified (holes filled). Returns 0, or a negative code of fw/status.h
 * with a one-line reason in err: FW_ECOVERAGE (too little decoded: scan again),
 * FW_ENOOUTLINE (no outline and no auto_margin), FW_EOFFEDGE (the outline misses the
 * wound's edge: the figures along the edge differ by over 5%), FW_ENOMEM, or the PDE_E*
 * code of the pdecore stage that refused (an outline that crosses itself or leaves the
 * image: the codes of pde_wound_margin_check; no wound at the aim point:
 * pde_wound_auto_margin's). */
int fw_measure(fw_scan *scan, const hal_capture *meta, const fw_measure_opts *opts,
               fw_measurement *out, char *err, size_t errlen);

/* fw_measure in a persistent context (fw/ctx.h): every full-image array and solver
 * workspace is c's and is reused; out's lid_* and mask stay valid until c's next
 * measurement (fw_measurement_free frees nothing then). */
int fw_measure_in(fw_ctx *c, fw_scan *scan, const hal_capture *meta, const fw_measure_opts *opts,
                  fw_measurement *out, char *err, size_t errlen);

/* Frees what the measurement owns. */
void fw_measurement_free(fw_measurement *m);

#endif
