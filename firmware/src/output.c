/*
 * PLY, PFM and PNG outputs of scans and measurements.
 */
#include "fw/output.h"
#include "fw/status.h"
#include "hal/capture.h"
#include "pdecore/wound.h"

#include <errno.h>
#include <math.h>
#include <png.h>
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
    size_t n = (size_t)s->width * (size_t)s->height;
    float *z = malloc(n * sizeof *z);
    if (z == NULL) {
        return fw_fail(err, errlen, FW_ENOMEM, "%s", path);
    }
    for (size_t k = 0; k < n; k++) {
        z[k] = isfinite(s->Z[k]) ? (float)s->Z[k] : NAN;
    }
    int rc = hal_pfm_write(path, s->width, s->height, z);
    free(z);
    if (rc) {
        snprintf(err, errlen, "%s: could not be written", path);
        return FW_EIO;
    }
    return 0;
}

/* a blue-green-yellow-red ramp for t in [0, 1] */
static void ramp(double t, uint8_t rgb[3])
{
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    double r = t < 0.5 ? 0 : (t - 0.5) * 2;
    double g = t < 0.5 ? t * 2 : 1 - (t - 0.5) * 1.2;
    double b = t < 0.5 ? 1 - t * 2 : 0;
    rgb[0] = (uint8_t)(255 * r);
    rgb[1] = (uint8_t)(255 * g);
    rgb[2] = (uint8_t)(255 * b);
}

static void plot(uint8_t *img, int w, int h, int x, int y, const uint8_t c[3])
{
    if (x >= 0 && y >= 0 && x < w && y < h) {
        memcpy(img + 3 * ((size_t)y * (size_t)w + (size_t)x), c, 3);
    }
}

static void line(uint8_t *img, int w, int h, double x0, double y0, double x1, double y1,
                 const uint8_t c[3])
{
    double len = fmax(fabs(x1 - x0), fabs(y1 - y0));
    int steps = (int)ceil(len) + 1;
    for (int i = 0; i <= steps; i++) {
        double t = (double)i / steps;
        int x = (int)lround(x0 + t * (x1 - x0)), y = (int)lround(y0 + t * (y1 - y0));
        for (int d = -1; d <= 1; d++) {
            plot(img, w, h, x + d, y, c);
            plot(img, w, h, x, y + d, c);
        }
    }
}

int fw_write_overlay_png(const char *path, const fw_scan *s, const fw_measurement *m, char *err,
                         size_t errlen)
{
    int w = s->width, h = s->height;
    size_t n = (size_t)w * (size_t)h;
    uint8_t *img = malloc(3 * n);
    if (img == NULL) {
        return fw_fail(err, errlen, FW_ENOMEM, "%s", path);
    }
    uint16_t maxv = 1;
    for (size_t k = 0; s->white != NULL && k < n; k++) {
        if (s->white[k] > maxv) {
            maxv = s->white[k];
        }
    }
    double maxdepth = m->report.m.max_depth_mm > 0.1 ? m->report.m.max_depth_mm : 1.0;
    for (size_t k = 0; k < n; k++) {
        uint8_t g = s->white != NULL ? (uint8_t)(255.0 * s->white[k] / maxv) : 128;
        uint8_t *px = img + 3 * k;
        px[0] = px[1] = px[2] = g;
        if (m->mask != NULL && m->mask[k] == PDE_WOUND_INSIDE && isfinite(s->Z[k]) &&
            isfinite(m->lid_Z[k])) {
            uint8_t c[3];
            ramp((s->Z[k] - m->lid_Z[k]) / maxdepth, c);
            for (int i = 0; i < 3; i++) {
                px[i] = (uint8_t)((px[i] + 2 * c[i]) / 3);
            }
        }
    }
    const uint8_t yellow[3] = {255, 230, 0}, cyan[3] = {0, 230, 255};
    for (int i = 0; i < m->margin_n; i++) {
        int j = (i + 1) % m->margin_n;
        line(img, w, h, m->margin[2 * i], m->margin[2 * i + 1], m->margin[2 * j],
             m->margin[2 * j + 1], yellow);
    }
    if (m->has_aim) {
        line(img, w, h, m->aim[0] - 12, m->aim[1], m->aim[0] + 12, m->aim[1], cyan);
        line(img, w, h, m->aim[0], m->aim[1] - 12, m->aim[0], m->aim[1] + 12, cyan);
    }
    FILE *f = fopen(path, "wb");
    if (f == NULL) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        free(img);
        return FW_EIO;
    }
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    png_infop info = png ? png_create_info_struct(png) : NULL;
    if (png == NULL || info == NULL || setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        fclose(f);
        free(img);
        snprintf(err, errlen, "%s: PNG encoding failed", path);
        return FW_EIO;
    }
    png_init_io(png, f);
    png_set_IHDR(png, info, (png_uint_32)w, (png_uint_32)h, 8, PNG_COLOR_TYPE_RGB,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    for (int y = 0; y < h; y++) {
        png_write_row(png, img + 3 * (size_t)y * (size_t)w);
    }
    png_write_end(png, NULL);
    png_destroy_write_struct(&png, &info);
    free(img);
    if (fclose(f) != 0) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        return FW_EIO;
    }
    return 0;
}
