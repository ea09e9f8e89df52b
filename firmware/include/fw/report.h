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
    struct { bool automatic; int vertices; } margin;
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

/* Writes the JSON object (one line per key group, UTF-8) to out. Returns 0 or -1. */
int fw_report_write_json(const fw_report *r, FILE *out);

/* Writes the clinician's text report to out. Returns 0 or -1. */
int fw_report_write_text(const fw_report *r, FILE *out);

#endif
