/*
 * Test captures made by code: a valid capture directory with every optional part (the
 * values chosen so that a lossy number printer would show: thirds, 0.1 + 0.2, sines),
 * seeded frame pixels, and helpers to edit a written manifest (a key path set to new
 * JSON, or raw text replaced). Shared by the tests in tests/hal/.
 */
#ifndef WOUNDSCAN_TESTS_CAPFIX_H
#define WOUNDSCAN_TESTS_CAPFIX_H

#include <cjson/cJSON.h>
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "hal/capture.h"

/* every test includes only part of this */
#define FX_UNUSED __attribute__((unused))

#define FX_W 64
#define FX_H 40
#define FX_BITS 10
#define FX_PROJ_W 1024
#define FX_PROJ_H 768

FX_UNUSED static uint32_t fx_next(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return *s >> 8;
}

/* A fresh directory under $TMPDIR, else /dev/shm (memory: the fuzz rewrites a file
 * thousands of times, which costs 0.5 ms an open on a loaded ext4 disk), else /tmp;
 * malloc'ed path. */
FX_UNUSED static char *fx_mkdtemp(void)
{
    const char *base = getenv("TMPDIR");
    if (base == NULL || *base == '\0') {
        base = access("/dev/shm", W_OK | X_OK) == 0 ? "/dev/shm" : "/tmp";
    }
    char *path = malloc(4096);
    snprintf(path, 4096, "%s/wscap-XXXXXX", base);
    if (mkdtemp(path) == NULL) {
        free(path);
        return NULL;
    }
    return path;
}

/* Removes a directory tree (not following symbolic links). */
FX_UNUSED static void fx_rmtree(const char *dir)
{
    if (dir == NULL) return;
    struct stat st;
    if (lstat(dir, &st) != 0) return;
    if (S_ISDIR(st.st_mode)) {
        DIR *d = opendir(dir);
        struct dirent *e;
        while (d != NULL && (e = readdir(d)) != NULL) {
            if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0) continue;
            char *p = malloc(strlen(dir) + strlen(e->d_name) + 2);
            sprintf(p, "%s/%s", dir, e->d_name);
            fx_rmtree(p);
            free(p);
        }
        if (d != NULL) closedir(d);
        rmdir(dir);
    } else {
        unlink(dir);
    }
}

/* Removes a test directory and frees its name. */
FX_UNUSED static void fx_done(char *dir)
{
    fx_rmtree(dir);
    free(dir);
}

/* The pixels of frame k: seeded, within 0..2^bits-1. */
FX_UNUSED static void fx_frame_pixels(int k, int bits, uint16_t *px)
{
    uint32_t s = 1000u + (uint32_t)k;
    uint32_t levels = 1u << bits;
    for (int i = 0; i < FX_W * FX_H; i++) {
        px[i] = (uint16_t)(fx_next(&s) % levels);
    }
    px[0] = 0;
    px[1] = (uint16_t)(levels - 1u); /* both ends of the range */
}

/* The ground-truth depth: a bowl, NaN in one corner (rays that hit nothing). */
FX_UNUSED static void fx_depth(float *d)
{
    for (int j = 0; j < FX_H; j++) {
        for (int i = 0; i < FX_W; i++) {
            double r2 = (i - 31.5) * (i - 31.5) + (j - 19.5) * (j - 19.5);
            d[j * FX_W + i] = (i < 4 && j < 3) ? NAN : (float)(150.0 + 5.0 * exp(-r2 / 100.0));
        }
    }
}

FX_UNUSED static void fx_mask(uint16_t *m)
{
    for (int j = 0; j < FX_H; j++) {
        for (int i = 0; i < FX_W; i++) {
            double r2 = (i - 31.5) * (i - 31.5) / 400.0 + (j - 19.5) * (j - 19.5) / 100.0;
            m[j * FX_W + i] = r2 < 1.0 ? 255 : 0;
        }
    }
}

#define FX_PHOTO_W 8
#define FX_PHOTO_H 6
FX_UNUSED static void fx_photo(uint8_t *rgb)
{
    uint32_t s = 77;
    for (int i = 0; i < 3 * FX_PHOTO_W * FX_PHOTO_H; i++) {
        rgb[i] = (uint8_t)fx_next(&s);
    }
}

/* The pattern list: white, black, Gray x bits 9..4 each with its inverse, Gray y bit 9,
 * phase x (period 32, 4 steps) and phase y (period 100/3, 3 steps). */
FX_UNUSED static int fx_patterns(pde_pattern *p)
{
    int n = 0;
    memset(p, 0, 32 * sizeof *p);
    p[n++].kind = PDE_PATTERN_WHITE;
    p[n++].kind = PDE_PATTERN_BLACK;
    for (int b = 9; b >= 4; b--) {
        for (int inv = 0; inv < 2; inv++) {
            p[n].kind = PDE_PATTERN_GRAY;
            p[n].axis = PDE_AXIS_X;
            p[n].bit = b;
            p[n++].inverted = inv != 0;
        }
    }
    p[n].kind = PDE_PATTERN_GRAY;
    p[n].axis = PDE_AXIS_Y;
    p[n++].bit = 9;
    for (int k = 0; k < 4; k++) {
        p[n].kind = PDE_PATTERN_PHASE;
        p[n].axis = PDE_AXIS_X;
        p[n].period = 32;
        p[n].steps = 4;
        p[n++].step = k;
    }
    for (int k = 0; k < 3; k++) {
        p[n].kind = PDE_PATTERN_PHASE;
        p[n].axis = PDE_AXIS_Y;
        p[n].period = (pde_real)(100.0 / 3.0);
        p[n].steps = 3;
        p[n++].step = k;
    }
    return n;
}

/* Fills cap with a complete valid capture of nframes (<= 22) frames. Outline and margin
 * are malloc'ed (hal_capture_free releases them). */
FX_UNUSED static void fx_fill(hal_capture *cap, int nframes)
{
    hal_capture_init(cap);
    snprintf(cap->captured_at, sizeof cap->captured_at, "2026-12-14T09:30:00Z");
    snprintf(cap->device_model, sizeof cap->device_model, "woundscan-sim");
    snprintf(cap->device_serial, sizeof cap->device_serial, "SIM-0001");
    snprintf(cap->device_firmware, sizeof cap->device_firmware, "0.1.0");
    cap->width = FX_W;
    cap->height = FX_H;
    cap->bit_depth = FX_BITS;
    cap->black_level = 16;
    pde_lens *c = &cap->rig.camera, *p = &cap->rig.projector;
    c->width = FX_W;
    c->height = FX_H;
    c->fx = 1400.0 + 1.0 / 3.0;
    c->fy = 1400.25;
    c->cx = 31.5;
    c->cy = 19.5;
    c->dist[0] = 0.1 + 0.2;
    c->dist[1] = -0.05;
    c->dist[2] = 1e-4;
    c->dist[3] = -2e-4;
    c->dist[4] = 1.0 / 3.0;
    p->width = FX_PROJ_W;
    p->height = FX_PROJ_H;
    p->fx = 1200;
    p->fy = 1200;
    p->cx = 511.5;
    p->cy = 383.5;
    double a = 20.0 * M_PI / 180.0;
    const double R[9] = {cos(a), 0, sin(a), 0, 1, 0, -sin(a), 0, cos(a)};
    for (int i = 0; i < 9; i++) cap->rig.R[i] = R[i];
    cap->rig.t[0] = -60.0 * cos(a);
    cap->rig.t[1] = 0.0;
    cap->rig.t[2] = 60.0 * sin(a);
    snprintf(cap->calibration_id, sizeof cap->calibration_id, "SIM-0001-2026-12-01");
    snprintf(cap->calibration_date, sizeof cap->calibration_date, "2026-12-01");

    pde_pattern pats[32];
    int np = fx_patterns(pats);
    cap->nframes = nframes < np ? nframes : np;
    for (int k = 0; k < cap->nframes; k++) {
        hal_capture_frame *f = &cap->frames[k];
        snprintf(f->file, sizeof f->file, "frame_%03d.pgm", k);
        f->pattern = pats[k];
        f->exposure_us = 4000;
        f->gain = k == 0 ? 1.0 : -1.0;
        f->t_us = k * (1e6 / 60.0);
    }
    snprintf(cap->photo, sizeof cap->photo, "photo.ppm");
    cap->has_body_axis = true;
    cap->body_axis[0] = sin(0.1);
    cap->body_axis[1] = -cos(0.1);
    cap->has_aim = true;
    cap->aim[0] = 31.5;
    cap->aim[1] = 19.5;
    cap->outline_n = 5;
    cap->outline = malloc(5 * sizeof *cap->outline);
    for (int i = 0; i < 5; i++) {
        cap->outline[i][0] = 31.5 + 20.0 * cos(2 * M_PI * i / 5);
        cap->outline[i][1] = 19.5 + 10.0 * sin(2 * M_PI * i / 5);
    }
    snprintf(cap->truth_depth, sizeof cap->truth_depth, "truth_depth.pfm");
    snprintf(cap->truth_mask, sizeof cap->truth_mask, "truth_mask.pgm");
    cap->truth_margin_n = 7;
    cap->truth_margin = malloc(7 * sizeof *cap->truth_margin);
    for (int i = 0; i < 7; i++) {
        cap->truth_margin[i][0] = 31.5 + 20.0 * cos(2 * M_PI * i / 7);
        cap->truth_margin[i][1] = 19.5 + 10.0 * sin(2 * M_PI * i / 7);
    }
    cap->has_truth_metrics = true;
    cap->truth.area_mm2 = M_PI * 20 * 10 / 64.0;
    cap->truth.projected_area_mm2 = 0.1 + 0.7;
    cap->truth.bed_area_mm2 = 4.0 / 3.0;
    cap->truth.volume_mm3 = 2.0 * M_PI * 20 * 10 * 5 / 3.0;
    /* raised_volume_mm3 stays NaN: absent */
    cap->truth.max_depth_mm = 5.0;
    cap->truth.mean_depth_mm = 2.5 + 1e-15;
    cap->truth.perimeter_mm = 1e-300;
    cap->truth.length_mm = 40;
    cap->truth.width_mm = 20;
}

/* Writes frames, truth maps and photo of cap (as filled by fx_fill) into dir. */
FX_UNUSED static int fx_write_files(const char *dir, const hal_capture *cap)
{
    char path[4400];
    uint16_t px[FX_W * FX_H];
    for (int k = 0; k < cap->nframes; k++) {
        fx_frame_pixels(k, cap->bit_depth, px);
        snprintf(path, sizeof path, "%s/%s", dir, cap->frames[k].file);
        int e = hal_pgm_write(path, FX_W, FX_H, cap->bit_depth == 8 ? 255 : (1 << cap->bit_depth) - 1, px);
        if (e) return e;
    }
    float d[FX_W * FX_H];
    fx_depth(d);
    snprintf(path, sizeof path, "%s/%s", dir, cap->truth_depth);
    int e = hal_pfm_write(path, FX_W, FX_H, d);
    if (e) return e;
    fx_mask(px);
    snprintf(path, sizeof path, "%s/%s", dir, cap->truth_mask);
    if ((e = hal_pgm_write(path, FX_W, FX_H, 255, px))) return e;
    uint8_t rgb[3 * FX_PHOTO_W * FX_PHOTO_H];
    fx_photo(rgb);
    snprintf(path, sizeof path, "%s/%s", dir, cap->photo);
    return hal_ppm_write(path, FX_PHOTO_W, FX_PHOTO_H, rgb);
}

/* A complete capture of nframes frames in a new directory; returns the directory
 * (malloc'ed) and, when out != NULL, the capture as filled (caller frees both). */
FX_UNUSED static char *fx_make(int nframes, hal_capture **out)
{
    char *dir = fx_mkdtemp();
    if (dir == NULL) return NULL;
    hal_capture *cap = malloc(sizeof *cap);
    fx_fill(cap, nframes);
    char err[256];
    int e = fx_write_files(dir, cap);
    if (e == 0) e = hal_capture_write_manifest(dir, cap, err, sizeof err);
    if (e) {
        fprintf(stderr, "fx_make: %d %s\n", e, err);
        fx_rmtree(dir);
        free(dir);
        hal_capture_free(cap);
        free(cap);
        return NULL;
    }
    if (out != NULL) {
        *out = cap;
    } else {
        hal_capture_free(cap);
        free(cap);
    }
    return dir;
}

/* ---- editing a written manifest --------------------------------------------------------- */

FX_UNUSED static char *fx_read_text(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = malloc((size_t)n + 1);
    size_t got = fread(buf, 1, (size_t)n, f);
    fclose(f);
    buf[got] = '\0';
    if (len != NULL) *len = got;
    return buf;
}

FX_UNUSED static int fx_write_bytes(const char *path, const void *data, size_t len)
{
    FILE *f = fopen(path, "wb");
    if (f == NULL) return -1;
    size_t put = fwrite(data, 1, len, f);
    fclose(f);
    return put == len ? 0 : -1;
}

FX_UNUSED static char *fx_manifest_path(const char *dir)
{
    char *p = malloc(4200);
    snprintf(p, 4200, "%s/capture.json", dir);
    return p;
}

/* Sets the member at a path like "calibration.camera.dist[2]" or "frames[3].pattern.bit"
 * to the JSON text `value` (NULL deletes it; a missing last member is added). */
FX_UNUSED static int fx_json_set(const char *dir, const char *path, const char *value)
{
    char *mp = fx_manifest_path(dir);
    char *text = fx_read_text(mp, NULL);
    cJSON *root = text != NULL ? cJSON_Parse(text) : NULL;
    free(text);
    if (root == NULL) {
        free(mp);
        return -1;
    }
    cJSON *node = root, *parent = NULL;
    char key[128] = "";
    int index = -1;
    const char *s = path;
    while (*s) {
        parent = node;
        index = -1;
        if (*s == '[') {
            index = atoi(s + 1);
            s = strchr(s, ']') + 1;
            node = cJSON_GetArrayItem(parent, index);
        } else {
            size_t n = strcspn(s, ".[");
            memcpy(key, s, n);
            key[n] = '\0';
            s += n;
            node = cJSON_GetObjectItemCaseSensitive(parent, key);
        }
        if (*s == '.') s++;
        if (node == NULL && *s) {
            cJSON_Delete(root);
            free(mp);
            return -1;
        }
    }
    if (value == NULL) {
        if (index >= 0) cJSON_DeleteItemFromArray(parent, index);
        else cJSON_DeleteItemFromObjectCaseSensitive(parent, key);
    } else {
        /* raw, so that values cJSON would print otherwise (1e999) reach the reader */
        cJSON *chk = cJSON_Parse(value);
        cJSON *v = chk != NULL ? cJSON_CreateRaw(value) : NULL;
        cJSON_Delete(chk);
        if (v == NULL) {
            cJSON_Delete(root);
            free(mp);
            return -1;
        }
        if (index >= 0) cJSON_ReplaceItemInArray(parent, index, v);
        else if (node != NULL) cJSON_ReplaceItemInObjectCaseSensitive(parent, key, v);
        else cJSON_AddItemToObject(parent, key, v);
    }
    char *out = cJSON_Print(root);
    cJSON_Delete(root);
    int e = fx_write_bytes(mp, out, strlen(out));
    free(out);
    free(mp);
    return e;
}

/* Replaces the first occurrence of `from` in the manifest's text by `to`. */
FX_UNUSED static int fx_text_replace(const char *dir, const char *from, const char *to)
{
    char *mp = fx_manifest_path(dir);
    size_t n = 0;
    char *text = fx_read_text(mp, &n);
    char *at = text != NULL ? strstr(text, from) : NULL;
    if (at == NULL) {
        free(text);
        free(mp);
        return -1;
    }
    size_t pre = (size_t)(at - text), fl = strlen(from), tl = strlen(to);
    char *out = malloc(n - fl + tl + 1);
    memcpy(out, text, pre);
    memcpy(out + pre, to, tl);
    memcpy(out + pre + tl, at + fl, n - pre - fl + 1);
    int e = fx_write_bytes(mp, out, n - fl + tl);
    free(out);
    free(text);
    free(mp);
    return e;
}

#endif
