/*
 * The fault matrix: every HAL and simulator fault knob, the simulator's hand tremor and
 * the V4L2 emulator's driver faults, each at three strengths, through the whole
 * measurement (the device, the capture session, decoding, fw_measure) of one simulated
 * wound, against its true area and volume. Shared by the report (tools/faultmatrix.c,
 * `make fault-matrix`, `make reliability`) and the test (tests/firmware/
 * test_faultmatrix.c, in `make test` at the middle strength).
 *
 * The rule a cell must keep is a right number or a refusal that names the cause:
 *  - measured: within 5% of the truth in area and in volume, and within 3 reported sd;
 *  - refused: with a status code that names the fault's cause, one of the codes listed
 *    for the knob below (fw/status.h: FW_ESTEP for a projector out of step, FW_EDAMAGED
 *    for damaged frames, FW_ELOST for frames lost (dropped, I/O errors, late) more often
 *    than the session retakes them, FW_EGAMMA, FW_EMOVED, FW_ESATURATED, FW_EDARK,
 *    FW_EOFFEDGE for an outline off the wound's edge; the HAL's HAL_ENODEV for a camera
 *    gone). A coverage refusal (FW_ECOVERAGE, "too little decoded") counts as the
 *    decoder's cause that fw_measure appends to it (pde_sl_judge's, as
 *    fw_scan_cause_code gives it), when there is one. A generic failure, a timeout or a coverage refusal without a cause
 *    does not name it.
 * A knob marked known is an open case owned elsewhere: it is run and shown but not
 * judged (none is now; the outline trace jitter, once known, is judged like the rest).
 *
 * Static functions in a header: each C file of tools/ is a program of its own.
 */
#ifndef WOUNDSCAN_TOOLS_FMATRIX_H
#define WOUNDSCAN_TOOLS_FMATRIX_H

#include "fw/measure.h"
#include "fw/scan.h"
#include "fw/status.h"
#include "hal/backend.h"
#include "hal/capture.h"
#include "hal/hal.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>

#define FM_MAX_CAUSES 4

typedef struct fm_knob {
    const char *device;     /* "sim" or "v4l2emu" */
    const char *name;       /* the option as the device takes it */
    const char *what;       /* for the table */
    const char *value[3];   /* mild, medium, strong */
    int causes[FM_MAX_CAUSES]; /* codes whose refusal names this fault's cause (0 ends) */
    const char *known;      /* not judged: why (NULL: judged) */
} fm_knob;

static const fm_knob g_fm_knobs[] = {
    {"sim", "drop", "frames dropped (probability, or every N)", {"0.05", "0.2", "%3"}, {FW_ELOST}, NULL},
    {"sim", "latency", "projector latency (frames)", {"1", "2", "4"}, {FW_ESTEP}, NULL},
    {"sim", "late", "frames flagged late", {"0.05", "0.2", "%3"}, {FW_ELOST}, NULL},
    {"sim", "drift", "hand drift (mm/s)", {"1/0/0", "5/0/0", "20/0/0"}, {FW_EMOVED}, NULL},
    {"sim", "tremor_rms", "hand tremor (mm RMS, per unit time)", {"0.1", "0.3", "1"}, {FW_EMOVED}, NULL},
    {"sim", "shift", "image shift (px per frame)", {"0.1/0", "0.5/0", "2/0"}, {FW_EMOVED}, NULL},
    {"sim", "jitter", "outline trace jitter (mm RMS)", {"0.5", "2", "3"}, {FW_EOFFEDGE}, NULL},
    {"sim", "dup", "frames delivered twice", {"0.05", "0.2", "%3"}, {0}, NULL},
    {"sim", "sync", "frame-to-pattern offset (frames)", {"-1", "1", "2"}, {FW_ESTEP}, NULL},
    {"sim", "corrupt", "frames silently damaged (a band of noise)", {"0.05", "0.2", "%3"}, {FW_EDAMAGED}, NULL},
    {"sim", "eio", "device I/O errors", {"0.02", "0.1", "@5"}, {FW_ELOST}, NULL},
    {"sim", "buferr", "buffers flagged corrupt", {"0.05", "0.2", "%3"}, {FW_EDAMAGED}, NULL},
    {"sim", "gain", "camera gain error", {"0.8", "1.2", "2"}, {FW_ESATURATED}, NULL},
    {"sim", "pgamma", "uncorrected projector gamma", {"1.5", "2.2", "3"}, {FW_EGAMMA}, NULL},
    {"sim", "expo", "exposure factor", {"0.5", "2", "5"}, {FW_ESATURATED, FW_EDARK}, NULL},
    {"v4l2emu", "drop", "V4L2: frames no buffer received", {"@5", "%7", "%3"}, {FW_ELOST}, NULL},
    {"v4l2emu", "buferr", "V4L2: V4L2_BUF_FLAG_ERROR", {"@5", "%7", "%3"}, {FW_EDAMAGED}, NULL},
    {"v4l2emu", "short", "V4L2: bytesused half the image", {"@5", "%7", "%3"}, {FW_EDAMAGED}, NULL},
    {"v4l2emu", "eintr", "V4L2: DQBUF fails with EINTR", {"@5", "%7", "%3"}, {FW_ELOST}, NULL},
    {"v4l2emu", "eagain", "V4L2: DQBUF EAGAIN after poll", {"@5", "%7", "%3"}, {FW_ELOST}, NULL},
    {"v4l2emu", "pollerr", "V4L2: poll reports POLLERR", {"@5", "%7", "%3"}, {FW_ELOST}, NULL},
    {"v4l2emu", "eio", "V4L2: DQBUF fails with EIO", {"@5", "%7", "%3"}, {FW_ELOST}, NULL},
    {"v4l2emu", "unplug", "V4L2: the device goes away", {"@5", "@12", "@0"}, {HAL_ENODEV}, NULL},
};

#define FM_NKNOBS ((int)(sizeof g_fm_knobs / sizeof g_fm_knobs[0]))

typedef struct fm_cell {
    bool measured;
    int rc;                      /* the refusal's code (0 when measured) */
    double area_err, vol_err;    /* relative */
    double area_z, vol_z;        /* |error| / reported sd */
    double motion_px, gamma;     /* what the capture's checks saw (fw_scan), -1 / 0 unknown */
    char why[512];
} fm_cell;

enum fm_verdict { FM_RIGHT, FM_WRONG, FM_NAMED, FM_UNNAMED, FM_KNOWN };

static void fm_run(const char *spec, fm_cell *c)
{
    memset(c, 0, sizeof *c);
    c->motion_px = -1;
    hal_device dev;
    const hal_backend *b = NULL;
    char err[512] = "";
    int rc = hal_device_open(spec, &dev, &b, err, sizeof err);
    if (rc != 0) {
        c->rc = rc < 0 ? rc : HAL_EINVAL;
        snprintf(c->why, sizeof c->why, "%s", err);
        return;
    }
    const hal_capture *cap = dev.capture;
    static fw_scan s;
    rc = fw_scan_run(&dev, NULL, &s, err, sizeof err);
    c->motion_px = s.motion_px;
    c->gamma = s.gamma;
    if (rc == 0) {
        static fw_measurement m;
        fw_measure_opts mo = fw_measure_defaults();
        memset(&m, 0, sizeof m);
        rc = fw_measure(&s, cap, &mo, &m, err, sizeof err);
        if (rc == 0 && cap != NULL && cap->has_truth_metrics) {
            const fw_report *r = &m.report;
            double ta = cap->truth.area_mm2, tv = cap->truth.volume_mm3;
            c->measured = true;
            c->area_err = (r->m.area_mm2 - ta) / ta;
            c->vol_err = (r->m.volume_mm3 - tv) / tv;
            c->area_z = r->sd.area_mm2 > 0 ? fabs(r->m.area_mm2 - ta) / r->sd.area_mm2 : INFINITY;
            c->vol_z = r->sd.volume_mm3 > 0 ? fabs(r->m.volume_mm3 - tv) / r->sd.volume_mm3 : INFINITY;
        } else if (rc == 0) {
            rc = HAL_EINVAL;
            snprintf(err, sizeof err, "measured, but the device gives no truth");
        }
        fw_measurement_free(&m);
        fw_scan_free(&s);
    }
    if (rc == FW_ECOVERAGE && fw_scan_cause_code(s.verdict.cause) != 0) {
        /* too little decoded, with the decoder's cause appended to the line (measure.c):
         * the cause is that one */
        rc = fw_scan_cause_code(s.verdict.cause);
    }
    if (rc != 0) {
        c->rc = rc;
        snprintf(c->why, sizeof c->why, "%s", err);
    }
    b->close(&dev);
}

static enum fm_verdict fm_judge(const fm_knob *k, const fm_cell *c)
{
    if (k != NULL && k->known != NULL) {
        return FM_KNOWN;
    }
    if (c->measured) {
        return fabs(c->area_err) > 0.05 || fabs(c->vol_err) > 0.05 || c->area_z > 3 || c->vol_z > 3
                   ? FM_WRONG
                   : FM_RIGHT;
    }
    for (int i = 0; k != NULL && i < FM_MAX_CAUSES && k->causes[i] != 0; i++) {
        if (c->rc == k->causes[i]) {
            return FM_NAMED;
        }
    }
    return FM_UNNAMED;
}

/* the cell's device string */
static void fm_spec(char *out, size_t len, const char *scene, unsigned long long seed,
                    const fm_knob *k, const char *value)
{
    if (k == NULL) {
        snprintf(out, len, "sim:%s,seed=%llu", scene, seed);
    } else {
        snprintf(out, len, "%s:%s,seed=%llu,%s=%s", k->device, scene, seed, k->name, value);
    }
}

/* a reason fit for a table cell (no '|', no line breaks) */
__attribute__((unused)) static void fm_text(const char *s, FILE *f)
{
    for (; *s; s++) {
        fputc(*s == '|' ? '/' : (*s == '\n' ? ' ' : *s), f);
    }
}

__attribute__((unused)) static const char *fm_verdict_word(enum fm_verdict v)
{
    switch (v) {
    case FM_RIGHT: return "measured";
    case FM_WRONG: return "**WRONG**";
    case FM_NAMED: return "refused";
    case FM_UNNAMED: return "**refused, cause not named**";
    default: return "known (not judged)";
    }
}

__attribute__((unused)) static void fm_header(FILE *f)
{
    fprintf(f, "| knob | fault | outcome | area error | volume error | image motion, gamma |\n"
               "|---|---|---|---|---|---|\n");
}

__attribute__((unused)) static void fm_row(FILE *f, const fm_knob *k, const char *v, const fm_cell *c)
{
    if (k == NULL) {
        fprintf(f, "| (none) | no fault | ");
    } else {
        fprintf(f, "| %s%s=%s | %s | ", strcmp(k->device, "sim") == 0 ? "" : "v4l2emu ", k->name, v,
                k->what);
    }
    enum fm_verdict vd = fm_judge(k, c);
    if (c->measured) {
        fprintf(f, "%s | %+.1f%% (%.1f sd) | %+.1f%% (%.1f sd) | ", fm_verdict_word(vd),
                100 * c->area_err, c->area_z, 100 * c->vol_err, c->vol_z);
    } else {
        fprintf(f, "%s | ", fm_verdict_word(vd));
        fm_text(c->why, f);
        fprintf(f, " | | ");
    }
    if (c->motion_px >= 0) {
        fprintf(f, "%.1f px", c->motion_px);
    }
    if (c->gamma > 0) {
        fprintf(f, "%s%.2f", c->motion_px >= 0 ? ", " : "", c->gamma);
    }
    fprintf(f, " |\n");
}

#endif
