/*
 * Manual measurements as a PDE wound template (pdecore/template.h, issue 16): what
 * `woundscan template` prints and `woundscan visit --manual` stores. The figures are the
 * template's with their sd: the template library's scatter for the class combined with
 * the ruler's (--ruler-sd, 1 mm on each of L, W and D unless given).
 */
#ifndef WOUNDSCAN_FW_TEMPLATE_H
#define WOUNDSCAN_FW_TEMPLATE_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include <cjson/cJSON.h>

#include "pdecore/template.h"

#define FW_TEMPLATE_RULER_SD_MM 1.0  /* the default sd of each hand measurement */
#define FW_TEMPLATE_RECORD_MAX 1024

/* The usage lines of the template options (shared by template and visit --manual). */
extern const char *const fw_template_usage;

/* The defaults: an elliptic bowl on flat skin, ruler sd FW_TEMPLATE_RULER_SD_MM. */
void fw_template_defaults(pde_template_input *in);

/* Parses the template option at argv[*i] of command cmd: --length, --width, --depth,
 * --class [MARGIN-]BED or MARGIN (ellipse|irregular, bowl|crater|abrasion|slope),
 * --roughness R, --limb-radius MM, --ruler-sd MM (strict numbers, hal/text.h). Returns 1
 * when it took the option (and its value: *i advanced), 0 when argv[*i] is not one of
 * them, 2 after printing a usage error. */
int fw_template_option(const char *cmd, int argc, char **argv, int *i, pde_template_input *in);

/* Parses "L,W,D" (mm, three strict numbers) into in. Returns 0, or 2 after a usage error
 * naming cmd. */
int fw_template_parse_lwd(const char *cmd, const char *s, pde_template_input *in);

/* A built template and its compact record (pde_record version 2, "template, not scanned":
 * the bed and lid patches, the figures and their sd). */
typedef struct fw_template_result {
    pde_template t;
    uint8_t record[FW_TEMPLATE_RECORD_MAX];
    size_t record_bytes;
} fw_template_result;

/* Checks in (one line in err naming what is wrong), builds the template and encodes its
 * record. Returns 0, FW_EINVAL (bad measurements) or FW_EMODEL (the builder refused). */
int fw_template_make(const pde_template_input *in, fw_template_result *out, char *err,
                     size_t errlen);

/* The template as JSON (the measurements, class, figures with sd, the patches'
 * coefficients in the record layout, the record as hex), or NULL when out of memory. */
cJSON *fw_template_json(const pde_template_input *in, const fw_template_result *r);

/* The same as text lines. */
void fw_template_write_text(const pde_template_input *in, const fw_template_result *r, FILE *f);

#endif
