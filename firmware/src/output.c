/*
 * PLY, PFM and PNG outputs of scans and measurements.
 */
#include "fw/output.h"
#include "fw/chart.h"
#include "fw/status.h"
#include "hal/capture.h"
#include "pdecore/wound.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* the largest depth step across a face, mm: beyond it two pixels are not one surface */
#define MAX_FACE_JUMP_MM 3.0

typedef struct mesh_part {
    const pde_real *X, *Y, *Z;
    const uint8_t *mask;   /* NULL: every valid pixel; else pixels where mask[k] >= min_mask */
    uint8_t min_mask;
    uint8_t rgb[3];
} mesh_part;

static bool part_has(const mesh_part *p, size_t k)
{
    return isfinite(p->Z[k]) && isfinite(p->X[k]) && isfinite(p->Y[k]) &&
           (p->mask == NULL || p->mask[k] >= p->min_mask);
}

static bool face_ok(const mesh_part *p, size_t a, size_t b, size_t c)
{
    double za = p->Z[a], zb = p->Z[b], zc = p->Z[c];
    double lo = fmin(za, fmin(zb, zc)), hi = fmax(za, fmax(zb, zc));
    return hi - lo <= MAX_FACE_JUMP_MM;
}

static void put_f32(FILE *f, double v)
{
    float x = (float)v;
    uint8_t b[4];
    memcpy(b, &x, 4); /* the host is little-endian (x86-64, aarch64) */
    fwrite(b, 1, 4, f);
}

static void put_i32(FILE *f, int32_t v)
{
    uint8_t b[4] = {(uint8_t)v, (uint8_t)(v >> 8), (uint8_t)(v >> 16), (uint8_t)(v >> 24)};
    fwrite(b, 1, 4, f);
}

static int write_ply(const char *path, int w, int h, const mesh_part *parts, int nparts,
                     char *err, size_t errlen)
{
    size_t n = (size_t)w * (size_t)h;
    int32_t *index = malloc(n * sizeof *index * (size_t)nparts);
    if (index == NULL) {
        return fw_fail(err, errlen, FW_ENOMEM, "%s", path);
    }
    size_t nv = 0, nf = 0;
    for (int p = 0; p < nparts; p++) {
        int32_t *ix = index + (size_t)p * n;
        for (size_t k = 0; k < n; k++) {
            ix[k] = part_has(&parts[p], k) ? (int32_t)nv++ : -1;
        }
        for (int j = 0; j + 1 < h; j++) {
            for (int i = 0; i + 1 < w; i++) {
                size_t a = (size_t)j * (size_t)w + (size_t)i, b = a + 1, c = a + (size_t)w, d = c + 1;
                if (ix[a] >= 0 && ix[b] >= 0 && ix[c] >= 0 && face_ok(&parts[p], a, b, c)) {
                    nf++;
                }
                if (ix[b] >= 0 && ix[d] >= 0 && ix[c] >= 0 && face_ok(&parts[p], b, d, c)) {
                    nf++;
                }
            }
        }
    }
    FILE *f = fopen(path, "wb");
    if (f == NULL) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        free(index);
        return FW_EIO;
    }
    fprintf(f, "ply\nformat binary_little_endian 1.0\ncomment WoundScan surface, camera frame, mm\n"
               "element vertex %zu\nproperty float x\nproperty float y\nproperty float z\n"
               "property uchar red\nproperty uchar green\nproperty uchar blue\n"
               "element face %zu\nproperty list uchar int vertex_indices\nend_header\n",
            nv, nf);
    for (int p = 0; p < nparts; p++) {
        for (size_t k = 0; k < n; k++) {
            if (index[(size_t)p * n + k] >= 0) {
                put_f32(f, parts[p].X[k]);
                put_f32(f, parts[p].Y[k]);
                put_f32(f, parts[p].Z[k]);
                fwrite(parts[p].rgb, 1, 3, f);
            }
        }
    }
    for (int p = 0; p < nparts; p++) {
        const int32_t *ix = index + (size_t)p * n;
        for (int j = 0; j + 1 < h; j++) {
            for (int i = 0; i + 1 < w; i++) {
                size_t a = (size_t)j * (size_t)w + (size_t)i, b = a + 1, c = a + (size_t)w, d = c + 1;
                /* counter-clockwise seen from the camera (+y is down in the image) */
                if (ix[a] >= 0 && ix[b] >= 0 && ix[c] >= 0 && face_ok(&parts[p], a, b, c)) {
                    fputc(3, f);
                    put_i32(f, ix[a]);
                    put_i32(f, ix[c]);
                    put_i32(f, ix[b]);
                }
                if (ix[b] >= 0 && ix[d] >= 0 && ix[c] >= 0 && face_ok(&parts[p], b, d, c)) {
                    fputc(3, f);
                    put_i32(f, ix[b]);
                    put_i32(f, ix[c]);
                    put_i32(f, ix[d]);
                }
            }
        }
    }
    free(index);
    if (fclose(f) != 0) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        return FW_EIO;
    }
    return 0;
}

int fw_write_scan_ply(const char *path, const fw_scan *s, char *err, size_t errlen)
{
    mesh_part p = {s->X, s->Y, s->Z, NULL, 0, {200, 200, 200}};
    return write_ply(path, s->width, s->height, &p, 1, err, errlen);
}

int fw_write_measure_ply(const char *path, const fw_scan *s, const fw_measurement *m, char *err,
                         size_t errlen)
{
    mesh_part parts[2] = {
        {s->X, s->Y, s->Z, m->mask, PDE_WOUND_RING, {200, 90, 80}},
        {m->lid_X, m->lid_Y, m->lid_Z, m->mask, PDE_WOUND_INSIDE, {120, 200, 120}},
    };
    return write_ply(path, s->width, s->height, parts, 2, err, errlen);
}

int fw_write_scan_pfm(const char *path, const fw_scan *s, char *err, size_t errlen)
{
    int rc = hal_pfm_write_double(path, s->width, s->height, s->Z);
    if (rc == HAL_ENOMEM) {
        return fw_fail(err, errlen, FW_ENOMEM, "%s", path);
    }
    if (rc) {
        snprintf(err, errlen, "%s: could not be written", path);
        return FW_EIO;
    }
    return 0;
}

/* the overlay (fw/chart.h) with its depth legend and 10 mm scale bar */
int fw_write_overlay_png(const char *path, const fw_scan *s, const fw_measurement *m, char *err,
                         size_t errlen)
{
    fw_font *f = NULL;
    if (fw_font_open(&f, err, errlen) != 0) {
        return FW_EIO;
    }
    fw_image im;
    if (fw_chart_overlay(&im, s, m) != 0) {
        fw_font_close(f);
        return fw_fail(err, errlen, FW_ENOMEM, "%s", path);
    }
    int px = im.w > 640 ? 16 : 8;
    fw_chart_legend(&im, f, im.w - 110, 50, im.h / 3, m->report.m.max_depth_mm);
    double mmpx = fw_chart_mm_per_px(s, m);
    if (mmpx > 0) {
        fw_chart_scale_bar(&im, f, px + 10, im.h - px - 10, 1.0 / mmpx);
    }
    fw_font_close(f);
    int rc = fw_image_write_png(&im, path, err, errlen);
    fw_image_free(&im);
    return rc;
}
