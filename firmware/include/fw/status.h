/*
 * The firmware's status codes and the one place where any code becomes words.
 *
 * Three families of negative codes reach the firmware, in ranges that do not overlap:
 *   pdecore   PDE_E*  (pdecore/pde.h)   -22, -28, -33, -34, -60 .. -66
 *   HAL       HAL_E*  (hal/hal.h)       -4, -5, -11, -12, -16, -19, -22, -110, -200 .. -202
 *   firmware  FW_E*   (this file)       -300 .. -399
 * The one shared value, -22, means "an invalid argument" in both pdecore and the HAL,
 * and is worded once. 0 is success in every family.
 *
 * Who returns what (every int-returning fw_* function returns 0 or one of these):
 *  - fw_session_run (fw/session.h): HAL_E*, FW_ESTEP (a sync out of step), FW_EDAMAGED
 *    (damaged frames at every try), FW_ELOST (lost frames past the retakes), or its sink's code (the decode sink gives PDE_E*
 *    and FW_ENOMEM).
 *  - fw_scan_run, fw_scan_run_in (fw/scan.h): all three families; FW_EDEVICE when the
 *    device does not describe itself or its frames do not match its calibration,
 *    FW_ESYNC, FW_EMOVED, FW_EDARK, FW_EBLURRED or FW_ESATURATED when the decoder judges
 *    the capture unusable (its cause, pde_sl_judge), FW_ESTEP, FW_EGAMMA or FW_EMOVED
 *    when the capture's own checks find the cause (fw/framecheck.h), FW_ENOMEM.
 *  - fw_scan_alloc, fw_ctx_tri: FW_ENOMEM, and fw_ctx_tri pdecore/tri's PDE_E*.
 *  - fw_measure, fw_measure_in (fw/measure.h): PDE_E* from the pdecore stages,
 *    FW_ECOVERAGE ("scan again"), FW_ENOOUTLINE, FW_EOFFEDGE, FW_ENOMEM.
 *  - fw_report_write_json / _text (fw/report.h), fw_write_* (fw/output.h): FW_EIO,
 *    FW_ENOMEM.
 *  - fw_store_* (fw/store.h): FW_EINVAL, FW_ENOENT, FW_EBUSY, FW_EFULL, FW_ECORRUPT,
 *    FW_EVERSION, FW_EEXIST, FW_EIO, FW_ENOMEM (its FW_STORE_E* names are these).
 * Functions that take `char *err, size_t errlen` also write one line there saying what
 * failed and why; that line is what a user sees. Other helpers (report, output) leave
 * the wording to their caller.
 *
 * Writing a refusal: build the line with fw_fail, which appends the code's message, so
 * no raw number ever reaches a user:
 *     int rc = pde_grid_inpaint(...);
 *     if (rc) {
 *         return fw_fail(err, errlen, rc, "hole filling failed");
 *     }
 *   -> err = "hole filling failed: the iteration did not converge", returns rc.
 * A firmware-level refusal with its own cause (and the code a program may test):
 *     return fw_fail(err, errlen, FW_ECOVERAGE, "only %.0f%% of the image decoded", pct);
 *   -> "only 31% of the image decoded: too little of the scan could be decoded, scan again"
 */
#ifndef WOUNDSCAN_FW_STATUS_H
#define WOUNDSCAN_FW_STATUS_H

#include <stddef.h>

/* The firmware's own codes. New codes go at the end, below the last one, and get a
 * message in firmware/src/status.c (tests/firmware/test_status.c checks there is one). */
typedef enum fw_status {
    FW_OK = 0,
    FW_ENOMEM = -300,      /* memory for a buffer could not be had (malloc failed) */
    FW_EIO = -301,         /* a file could not be read or written (disk full, no access) */
    FW_ECOVERAGE = -302,   /* too little of the scan decoded where it matters: scan again */
    FW_ENOOUTLINE = -303,  /* the capture has no outline and none was asked to be proposed */
    FW_EDEVICE = -304,     /* the device does not say what it is (sensor size,
                              calibration), or its frames do not match what it says */
    FW_ESYNC = -305,       /* the frames do not fit the patterns (the hand moved, or the
                              camera and projector were out of step) */
    FW_EUSAGE = -306,      /* a command line or input file the program cannot use */
    /* the record store (fw/store.h) */
    FW_EINVAL = -307,      /* a value the store cannot take: an id, a date, a metric */
    FW_ENOENT = -308,      /* an unknown patient or wound */
    FW_EBUSY = -309,       /* the store is locked by another program */
    FW_EFULL = -310,       /* the disk is full */
    FW_ECORRUPT = -311,    /* not a WoundScan store, or a damaged one */
    FW_EVERSION = -312,    /* a store written by a newer WoundScan */
    FW_EEXIST = -313,      /* the wound exists with another patient or aetiology */
    /* a capture the decoder judged unusable (pde_sl_judge, fw/scan.h), besides FW_ESYNC */
    FW_EMOVED = -314,      /* the scanner or the patient moved during the sequence */
    FW_EDARK = -315,       /* too little projector light */
    FW_EBLURRED = -316,    /* out of focus or blurred */
    FW_ESATURATED = -317,  /* too bright: saturated */
    FW_ENOFORECAST = -318, /* the visits do not support a shape forecast (fw/forecast.h) */
    FW_EOFFEDGE = -319,    /* the outline misses the wound's edge the scan shows */
    /* causes the capture's own checks name (fw/framecheck.h, fw/session.h) */
    FW_ESTEP = -320,       /* the projector and camera are out of step by whole frames
                              (a projector latency, or a sync that names another pattern) */
    FW_EGAMMA = -321,      /* the projector's light is not linear in its input (an
                              uncorrected gamma) where the patterns need it linear */
    FW_EDAMAGED = -322,    /* a frame's data came damaged from the camera (flagged by the
                              driver, or a band of rows that reads as noise), again and again */
    FW_ELOST = -323        /* frames were lost (dropped, a device I/O error, late) more often
                              than the session retakes them (fw/session.h) */
} fw_status;

/* The first and last firmware code (FW_STATUS_FIRST >= code >= FW_STATUS_LAST). */
#define FW_STATUS_FIRST FW_ENOMEM
#define FW_STATUS_LAST FW_ELOST

/* The user's words for any code: 0, a PDE_E*, HAL_E* or FW_E* code. A constant
 * sentence fragment in lower case without a final full stop and without any number,
 * suitable after "what failed: "; never NULL. An unknown code gets a general sentence
 * (still without its number: report the code in a log, not to the user). */
const char *fw_status_message(int code);

/* Writes "WHAT: MESSAGE" into err (errlen bytes, truncated, always terminated; err may
 * be NULL when errlen is 0), where WHAT is printf(fmt, ...) and MESSAGE is
 * fw_status_message(code). Returns code, so a refusal is one statement. */
int fw_fail(char *err, size_t errlen, int code, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

#endif
