/*
 * The measurement report: what `woundscan measure` tells a nurse, as text a clinician
 * reads (cm, cm², mL, with uncertainties and the ruler figures for paper charts) and as
 * the JSON object of docs/measurements.md ("The report as JSON").
 */
#ifndef WOUNDSCAN_FW_REPORT_H
#define WOUNDSCAN_FW_REPORT_H

#include <stdbool.h>
#include <stdio.h>

#include "pdecore/wound.h"

#define FW_REPORT_MAX_WARNINGS 8

/* The figures: pdecore's one metrics struct (pdecore/wound.h), whose key table names
 * the JSON keys. */
typedef pde_metrics fw_metrics;

typedef struct fw_report {
    char capture[1024];
    char captured_at[64];
    fw_metrics m;
    fw_metrics sd;           /* one standard deviation of each figure where estimated (NaN
                                where not; the ruler figures have none) */
    struct {
        bool automatic;
        int vertices;
        /* the outline against the edge the scan shows (fw/measure.h): checked when an
         * edge was found; the trace's offsets from it (mm: mean, + on skin, - in the
         * wound; RMS; largest) and the share of its length beyond the edge's tolerance */
        bool checked;
        double trace_mean_mm, trace_rms_mm, trace_max_mm, off_fraction;
        /* the detected edge proposed instead (image points, 2 per vertex), when the
         * outline strays from it: borrowed from the fw_measurement, valid while it is */
        const double *proposed;
        int proposed_n;
    } margin;
    struct { int modes; double rms_mm; int record_bytes; double area_mm2, volume_mm3, record_rms_mm; } model;
    struct { double density_g_cm3, mass_g, solid_mass_g; } mass;
    struct {
        double valid_fraction, valid_fraction_in_margin;
        int nwarnings;
        const char *warnings[FW_REPORT_MAX_WARNINGS];
    } quality;
} fw_report;

/* Adds a warning (a constant string) if there is room. */
void fw_report_warn(fw_report *r, const char *warning);

/* Fills the ruler figures (L×W, ellipse, Kundin) and mean depth from the others
 * (pde_metrics_derive) and the mass from the volume and density. */
void fw_report_derive(fw_report *r);

/* Writes the JSON object (one line per key group, UTF-8) to out. Returns 0, FW_ENOMEM
 * or FW_EIO (fw/status.h; the caller words the message). */
int fw_report_write_json(const fw_report *r, FILE *out);

/* Writes the clinician's text report to out. Returns 0 or FW_EIO (a write failed). */
int fw_report_write_text(const fw_report *r, FILE *out);

#endif
