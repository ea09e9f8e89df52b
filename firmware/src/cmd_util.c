/*
 * What the woundscan commands of fw/cmd.h share.
 */
#include "fw/status.h"
#include "fw/cmd.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "fw/clock.h"

const char *const fw_cmd_usage =
    "       woundscan visit CAPTURE --db FILE --patient ID --wound ID [--date YYYY-MM-DD]\n"
    "                 [--site TEXT] [--snomed CODE] [--aetiology venous|diabetic-foot|pressure|\n"
    "                 arterial|surgical|other] [--outline FILE] [--auto-margin] [--note TEXT] [--json]\n"
    "       woundscan visit --manual L,W,D --db FILE --patient ID --wound ID [--class [MARGIN-]BED]\n"
    "                 [--roughness R] [--limb-radius MM] [--ruler-sd MM] [--date ...] [--json] ...\n"
    "         a visit measured by hand: the PDE template of L, W, D (mm; see template below),\n"
    "         stored as source 'template' beside the scanned visits\n"
    "       woundscan history --db FILE --patient ID [--wound ID] [--json] [--png OUT.png]\n"
    "                 [--forecast YYYY-MM-DD]  (the margin, area and volume forecast at that date,\n"
    "                 from 3 or more visits' margins; drawn dashed in the picture)\n"
    "       woundscan export --db FILE --patient ID --fhir OUT.json\n";

int fw_cmd_fail(const char *what, const char *why)
{
    fprintf(stderr, "woundscan: %s: %s\n", what, why);
    return 1;
}

void fw_cmd_store_damaged(void *ctx, const char *line)
{
    (void)ctx;
    fprintf(stderr, "woundscan: warning: %s\n", line);
}

int fw_cmd_usage_error(const char *cmd, const char *msg, const char *arg)
{
    fprintf(stderr, "woundscan %s: %s%s%s (woundscan --help)\n", cmd, msg, arg != NULL ? " " : "",
            arg != NULL ? arg : "");
    return 2;
}

int fw_cmd_options(int argc, char **argv, const char *const *names, const char **slots[],
                   bool *flags, int count)
{
    for (int i = 2; i < argc; i++) {
        if (strcmp(argv[i], "--help") == 0) {
            fputs("usage:\n", stdout);
            fputs(fw_cmd_usage, stdout);
            return -1;
        }
        int k = 0;
        while (k < count && strcmp(argv[i], names[k]) != 0) {
            k++;
        }
        if (k == count) {
            return fw_cmd_usage_error(argv[1], "unexpected argument", argv[i]);
        }
        if (slots[k] == NULL) {
            flags[k] = true;
        } else if (i + 1 >= argc) {
            return fw_cmd_usage_error(argv[1], "missing value of", argv[i]);
        } else {
            *slots[k] = argv[++i];
        }
    }
    return 0;
}

int fw_cmd_measure(const char *capture, const fw_measure_opts *mo, fw_cmd_shot *shot, char *err,
                   size_t errlen)
{
    memset(shot, 0, sizeof *shot);
    char spec[4200];
    struct stat st;
    /* a directory is replayed; NAME:ARG names a device */
    if (stat(capture, &st) == 0 || strchr(capture, ':') == NULL) {
        snprintf(spec, sizeof spec, "replay:%s", capture);
    } else {
        snprintf(spec, sizeof spec, "%s", capture);
    }
    int rc = hal_device_open(spec, &shot->dev, &shot->backend, err, errlen);
    if (rc != 0) {
        return rc;
    }
    shot->open = true;
    double t0 = fw_now_ms();
    rc = fw_scan_run(&shot->dev, NULL, &shot->scan, err, errlen);
    if (rc != 0) {
        return rc;
    }
    shot->scanned = true;
    rc = fw_measure(&shot->scan, shot->dev.capture, mo, &shot->m, err, errlen);
    if (rc != 0) {
        return rc;
    }
    shot->measured = true;
    shot->total_ms = fw_now_ms() - t0;
    snprintf(shot->m.report.capture, sizeof shot->m.report.capture, "%s", capture);
    return 0;
}

void fw_cmd_shot_free(fw_cmd_shot *shot)
{
    if (shot->measured) {
        fw_measurement_free(&shot->m);
    }
    if (shot->scanned) {
        fw_scan_free(&shot->scan);
    }
    if (shot->open) {
        shot->backend->close(&shot->dev);
    }
    memset(shot, 0, sizeof *shot);
}

/* FNV-1a over the numbers' decimal forms (independent of struct padding and of the
 * build's pde_real) */
static uint64_t fnv(uint64_t h, const char *s)
{
    for (; *s; s++) {
        h ^= (unsigned char)*s;
        h *= 1099511628211ull;
    }
    return h;
}

static uint64_t lens_hash(uint64_t h, const pde_lens *l)
{
    char b[512];
    snprintf(b, sizeof b, "%d %d %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g;", l->width, l->height,
             (double)l->fx, (double)l->fy, (double)l->cx, (double)l->cy, (double)l->dist[0],
             (double)l->dist[1], (double)l->dist[2], (double)l->dist[3], (double)l->dist[4]);
    return fnv(h, b);
}

void fw_cmd_calibration_id(const pde_rig *rig, char *buf, size_t len)
{
    uint64_t h = 14695981039346656037ull;
    h = lens_hash(h, &rig->camera);
    h = lens_hash(h, &rig->projector);
    char b[512];
    int o = 0;
    for (int i = 0; i < 9; i++) {
        o += snprintf(b + o, sizeof b - (size_t)o, "%.9g ", (double)rig->R[i]);
    }
    for (int i = 0; i < 3; i++) {
        o += snprintf(b + o, sizeof b - (size_t)o, "%.9g ", (double)rig->t[i]);
    }
    h = fnv(h, b);
    snprintf(buf, len, "rig-%016llx", (unsigned long long)h);
}
