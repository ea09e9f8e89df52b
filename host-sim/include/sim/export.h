/*
 * Writing a simulated capture directory (docs/capture-format.md) with its truth: the
 * frames of a pattern set rendered over the hand's trajectory, capture.json through
 * hal/capture.h, truth_depth.pfm, truth_mask.pgm, photo.ppm, and woundsim.json (the
 * scene, the optics, the seed and the stated numerical error of each truth metric; a
 * file the capture format does not list, so readers ignore it).
 */
#ifndef WOUNDSIM_EXPORT_H
#define WOUNDSIM_EXPORT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "pdecore/pattern.h"
#include "sim/render.h"
#include "sim/scene.h"
#include "sim/truth.h"
#include "hal/capture.h"

typedef struct sim_export_opts {
    const pde_pattern *patterns;  /* NULL: pde_pattern_standard_set */
    int npatterns;
    double trace_jitter_mm;       /* outline_px: 0 = the true margin */
    uint64_t seed;                /* sensor noise, tremor, trace jitter */
    int64_t frame_period_us;      /* default 16667 (60 Hz) */
    uint32_t exposure_us;         /* default 4000 */
    int truth_resolution;         /* default SIM_TRUTH_RES_DEFAULT */
    int margin_vertices;          /* truth.margin_px, default 360 */
    int outline_vertices;         /* outline_px, default 120 */
    bool photo;                   /* write photo.ppm (default true) */
    const char *captured_at;      /* NULL: "2026-01-01T00:00:00Z" (fixed, so that the
                                     same arguments give the same bytes) */
} sim_export_opts;

typedef struct sim_export_result {
    sim_truth truth;
    int nframes;
    int poses;                    /* geometry passes */
    double truth_cpu_s, geom_cpu_s, frames_cpu_s, write_cpu_s, total_cpu_s;
    double total_wall_s;
} sim_export_result;

void sim_export_defaults(sim_export_opts *o);

/* The pattern set arg names for this rig: a set of pde_pattern_named_set ("standard",
 * "fine-cue", ...) or a pattern list file (hal_patterns_read: a JSON array of the capture
 * format's pattern objects); every pattern is checked against the rig's projector
 * (pde_pattern_check). Writes up to cap patterns and the count. Returns 0, or -1 with a
 * one-line reason starting with arg in err. */
int sim_patterns_resolve(const char *arg, const pde_rig *rig, pde_pattern *out, int cap, int *count,
                         char *err, size_t errlen);

/* Fills cap (after hal_capture_init) with what a capture of this prepared scene says
 * beyond its frames: sensor, calibration, the frame list for patterns pats[0..np) (file
 * names, exposure, times; no pixels), aim point and body axis, the outline (the true
 * margin jittered by o->trace_jitter_mm), the true margin and, when truth is not NULL,
 * the true metrics. The outline and margin arrays are malloc'ed (hal_capture_free).
 * Used by sim_export_capture and by the "sim" HAL backend, whose device describes
 * itself this way. Returns 0, or -1 when out of memory. */
int sim_export_describe(const sim_scene *sc, const sim_export_opts *o, const sim_truth *truth,
                        const pde_pattern *pats, int np, hal_capture *cap);

/* Renders and writes the capture of a prepared scene into dir (created if missing;
 * existing files of the same names are replaced). Returns 0, or -1 with a one-line
 * reason in err. res may be NULL. */
int sim_export_capture(const sim_scene *sc, const sim_optics *optics, const sim_export_opts *o,
                       const char *dir, sim_export_result *res, char *err, size_t errlen);

#endif
