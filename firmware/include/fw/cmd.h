/*
 * The woundscan commands that live outside firmware/woundscan.c, one per file
 * (firmware/src/cmd_*.c), and what they share (firmware/src/cmd_util.c). Each command
 * takes main's argc/argv (argv[1] is the command's name) and returns the exit status:
 * 0 done, 1 refused with one line on stderr saying why, 2 usage error.
 */
#ifndef WOUNDSCAN_FW_CMD_H
#define WOUNDSCAN_FW_CMD_H

#include <stdbool.h>
#include <stddef.h>

#include "fw/measure.h"
#include "fw/scan.h"
#include "hal/backend.h"
#include "hal/capture.h"
#include "pdecore/camera.h"

/* woundscan visit CAPTURE --db FILE --patient ID --wound ID [...] */
int fw_cmd_visit(int argc, char **argv);
/* woundscan history --db FILE --patient ID [--wound ID] [--json] [--png OUT.png] */
int fw_cmd_history(int argc, char **argv);
/* woundscan export --db FILE --patient ID --fhir OUT.json */
int fw_cmd_export(int argc, char **argv);
/* woundscan template --length L --width W --depth D [...] (fw/template.h) */
int fw_cmd_template(int argc, char **argv);

/* The usage lines of these commands (for woundscan --help). */
extern const char *const fw_cmd_usage;

/* ---- shared ------------------------------------------------------------------------- */

/* One measured capture: the device, its scan and the measurement. */
typedef struct fw_cmd_shot {
    hal_device dev;
    const hal_backend *backend;
    bool open, scanned, measured;
    fw_scan scan;
    fw_measurement m;
    double total_ms;
} fw_cmd_shot;

/* Opens CAPTURE (a capture directory, or a device NAME:ARG), scans and measures it.
 * Returns 0, or the code of the step that refused (fw/status.h) with the reason in err;
 * free the shot with fw_cmd_shot_free either way. */
int fw_cmd_measure(const char *capture, const fw_measure_opts *mo, fw_cmd_shot *shot, char *err,
                   size_t errlen);
void fw_cmd_shot_free(fw_cmd_shot *shot);


/* The calibration's id: "rig-" and 16 hex digits of a hash of every calibration
 * number (the same rig gives the same id on every device and run). */
void fw_cmd_calibration_id(const pde_rig *rig, char *buf, size_t len);

/* Loads every wound of a patient (or only the one named) with its history; the caller
 * frees each (fw_history_free) and the array. Returns 0 or a FW_STORE_E* code. */
struct fw_history;
struct fw_store;
int fw_cmd_load_histories(struct fw_store *s, const char *patient, const char *only,
                          struct fw_history **out, int *n, char *err, size_t errlen);

/* Parses a command's options: names[i] ("--db") takes a value into *slots[i]; a name
 * with no slot (slots[i] NULL) is a flag set in flags[i]. Returns 0, 2 after a usage
 * line, or -1 after --help was printed (the caller exits 0). */
int fw_cmd_options(int argc, char **argv, const char *const *names, const char **slots[],
                   bool *flags, int count);

/* Prints "woundscan: WHAT: WHY" and returns 1; usage: "woundscan: MSG (woundscan
 * --help)" and returns 2. */
int fw_cmd_fail(const char *what, const char *why);
/* A record store's skipped row (fw_store_opts.damaged): "woundscan: warning: LINE" on
 * stderr. */
void fw_cmd_store_damaged(void *ctx, const char *line);
int fw_cmd_usage_error(const char *cmd, const char *msg, const char *arg);

#endif
