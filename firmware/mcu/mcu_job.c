/*
 * The host half of the microcontroller measurement (firmware/mcu/measure_mcu.c): reads a
 * capture directory, measures it on the host with the Linux firmware (fw_scan_run +
 * fw_measure, the figures of `woundscan measure CAPTURE --json`), and writes the job the
 * target reads through semihosting: the sensor, the calibration, each frame's pattern
 * and file (the target opens and streams the PGM frames itself, one at a time), the
 * capture's outline, and the host's figures the target compares with.
 *
 *   mcu-job CAPTURE JOB     exit 0, or 1 with one line on stderr
 *
 * The job is text, one record per line (firmware/mcu/mcu_job.h has the grammar), so
 * the target needs no JSON reader: a capture.json is read here, by hal's reader.
 */
#include "fw/measure.h"
#include "fw/scan.h"
#include "hal/backend.h"
#include "hal/capture.h"
#include "mcu_job.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int fail(const char *what, const char *why)
{
    fprintf(stderr, "mcu-job: %s: %s\n", what, why);
    return 1;
}

static void put_lens(FILE *f, const char *tag, const pde_lens *l)
{
    fprintf(f, "%s %d %d %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", tag,
            l->width, l->height, (double)l->fx, (double)l->fy, (double)l->cx, (double)l->cy,
            (double)l->dist[0], (double)l->dist[1], (double)l->dist[2], (double)l->dist[3],
            (double)l->dist[4]);
}

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: mcu-job CAPTURE JOB\n");
        return 2;
    }
    const char *dir = argv[1];
    char err[512] = "", spec[4200];
    hal_capture *cap = malloc(sizeof *cap);
    if (cap == NULL) {
        return fail(dir, "out of memory");
    }
    if (hal_capture_read(dir, cap, err, sizeof err) != 0) {
        free(cap);
        return fail(dir, err);
    }
    if (cap->outline_n < 3 || cap->outline_n > MCU_JOB_MAX_OUTLINE) {
        hal_capture_free(cap);
        free(cap);
        return fail(dir, "the capture has no outline of 3 to 1024 vertices");
    }

    /* the host's measurement, as woundscan measure */
    snprintf(spec, sizeof spec, "replay:%s", dir);
    hal_device dev;
    const hal_backend *backend = NULL;
    if (hal_device_open(spec, &dev, &backend, err, sizeof err) != 0) {
        hal_capture_free(cap);
        free(cap);
        return fail(dir, err);
    }
    fw_scan s;
    fw_measurement m;
    memset(&m, 0, sizeof m);
    int rc = fw_scan_run(&dev, NULL, &s, err, sizeof err);
    if (rc == 0) {
        rc = fw_measure(&s, dev.capture, NULL, &m, err, sizeof err);
        fw_measurement_free(&m);
        fw_scan_free(&s);
    }
    backend->close(&dev);
    if (rc != 0) {
        hal_capture_free(cap);
        free(cap);
        return fail(dir, err);
    }

    FILE *f = fopen(argv[2], "w");
    if (f == NULL) {
        hal_capture_free(cap);
        free(cap);
        return fail(argv[2], "cannot write");
    }
    fprintf(f, "%s\n", MCU_JOB_MAGIC);
    fprintf(f, "sensor %d %d %d\n", cap->width, cap->height, cap->bit_depth);
    put_lens(f, "camera", &cap->rig.camera);
    put_lens(f, "projector", &cap->rig.projector);
    fprintf(f, "R");
    for (int i = 0; i < 9; i++) {
        fprintf(f, " %.17g", (double)cap->rig.R[i]);
    }
    fprintf(f, "\nt %.17g %.17g %.17g\n", (double)cap->rig.t[0], (double)cap->rig.t[1],
            (double)cap->rig.t[2]);
    for (int k = 0; k < cap->nframes; k++) {
        const pde_pattern *p = &cap->frames[k].pattern;
        char path[4200];
        if (hal_capture_resolve(cap, cap->frames[k].file, path, sizeof path, err, sizeof err) != 0) {
            fclose(f);
            hal_capture_free(cap);
            free(cap);
            return fail(dir, err);
        }
        fprintf(f, "frame %d %d %d %d %.17g %d %d %s\n", (int)p->kind, (int)p->axis, p->bit,
                p->inverted ? 1 : 0, (double)p->period, p->steps, p->step, path);
    }
    for (int i = 0; i < cap->outline_n; i++) {
        fprintf(f, "outline %.17g %.17g\n", cap->outline[i][0], cap->outline[i][1]);
    }
    const fw_metrics *hm = &m.report.m;
    fprintf(f, "host %.17g %.17g %.17g\n", hm->area_mm2, hm->volume_mm3, hm->max_depth_mm);
    fprintf(f, "end\n");
    int bad = ferror(f);
    bad |= fclose(f) != 0;
    hal_capture_free(cap);
    free(cap);
    if (bad) {
        return fail(argv[2], "write error");
    }
    return 0;
}
