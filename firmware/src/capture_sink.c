/*
 * The capture writer sink and the tee (fw/capture_sink.h).
 */
#include "fw/capture_sink.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void fw_capture_sink_init(fw_capture_sink *c, const char *dir, const hal_capture *meta)
{
    memset(c, 0, sizeof *c);
    snprintf(c->dir, sizeof c->dir, "%s", dir);
    c->meta = meta;
}

static int cs_begin(void *ctx, const pde_pattern *patterns, int n)
{
    fw_capture_sink *c = ctx;
    if (n < 1 || n > HAL_CAPTURE_MAX_FRAMES) {
        snprintf(c->err, sizeof c->err, "%d frames do not fit a capture", n);
        return HAL_EINVAL;
    }
    c->patterns = patterns;
    c->n = n;
    c->written = 0;
    return 0;
}

static int cs_feed(void *ctx, const hal_frame *f, int k)
{
    fw_capture_sink *c = ctx;
    if (k != c->written) {
        snprintf(c->err, sizeof c->err, "frame %d came after %d frames", k, c->written);
        return HAL_ESTATE;
    }
    size_t n = (size_t)f->width * (size_t)f->height;
    if (n > c->scratch_n) {
        uint16_t *s = realloc(c->scratch, n * sizeof *s);
        if (s == NULL) {
            snprintf(c->err, sizeof c->err, "out of memory for a %dx%d frame", f->width, f->height);
            return HAL_ENOMEM;
        }
        c->scratch = s;
        c->scratch_n = n;
    }
    for (int y = 0; y < f->height; y++) {
        for (int x = 0; x < f->width; x++) {
            c->scratch[(size_t)y * (size_t)f->width + (size_t)x] = hal_frame_pixel(f, x, y);
        }
    }
    char path[4200];
    snprintf(path, sizeof path, "%s/frame_%03d.pgm", c->dir, k);
    int maxval = (1 << f->bit_depth) - 1;
    if (hal_pgm_write(path, f->width, f->height, maxval, c->scratch) != 0) {
        snprintf(c->err, sizeof c->err, "%s: cannot be written", path);
        return HAL_EIO;
    }
    if (k == 0) {
        c->t0 = f->timestamp_us;
    }
    c->t_us[k] = (double)(f->timestamp_us - c->t0);
    c->width = f->width;
    c->height = f->height;
    c->bit_depth = f->bit_depth;
    c->written++;
    return 0;
}

fw_sink fw_capture_sink_ops(fw_capture_sink *c)
{
    fw_sink s = {cs_begin, cs_feed, c, NULL};
    return s;
}

int fw_capture_sink_finish(fw_capture_sink *c, char *err, size_t errlen)
{
    if (c->written < 1 || c->written != c->n) {
        snprintf(err, errlen, "%s: %d of %d frames were captured", c->dir, c->written, c->n);
        return HAL_ESTATE;
    }
    hal_capture *cap = malloc(sizeof *cap);
    if (cap == NULL) {
        snprintf(err, errlen, "out of memory");
        return HAL_ENOMEM;
    }
    *cap = *c->meta; /* sensor, calibration, annotations (the arrays are the device's) */
    cap->dir[0] = '\0';
    cap->photo[0] = '\0';            /* files of the device's are not copied */
    cap->truth_depth[0] = '\0';
    cap->truth_mask[0] = '\0';
    int shift = c->meta->bit_depth - c->bit_depth;
    cap->width = c->width;
    cap->height = c->height;
    cap->bit_depth = c->bit_depth;
    cap->black_level = shift > 0 ? c->meta->black_level >> shift : c->meta->black_level;
    cap->nframes = c->written;
    for (int k = 0; k < c->written; k++) {
        hal_capture_frame *fr = &cap->frames[k];
        memset(fr, 0, sizeof *fr);
        snprintf(fr->file, sizeof fr->file, "frame_%03d.pgm", k);
        fr->pattern = c->patterns[k];
        fr->exposure_us = -1;
        fr->gain = -1;
        fr->t_us = c->t_us[k];
    }
    int rc = hal_capture_write_manifest(c->dir, cap, err, errlen);
    free(cap);
    return rc;
}

void fw_capture_sink_free(fw_capture_sink *c)
{
    free(c->scratch);
    c->scratch = NULL;
    c->scratch_n = 0;
}

/* ---- tee ---------------------------------------------------------------------------------- */

static int tee_begin(void *ctx, const pde_pattern *patterns, int n)
{
    fw_tee *t = ctx;
    int rc = t->a.begin(t->a.ctx, patterns, n);
    return rc ? rc : t->b.begin(t->b.ctx, patterns, n);
}

static int tee_feed(void *ctx, const hal_frame *f, int k)
{
    fw_tee *t = ctx;
    int rc = t->a.feed(t->a.ctx, f, k);
    return rc ? rc : t->b.feed(t->b.ctx, f, k);
}

fw_sink fw_sink_tee(fw_tee *t, fw_sink a, fw_sink b)
{
    t->a = a;
    t->b = b;
    fw_sink s = {tee_begin, tee_feed, t, NULL};
    return s;
}
