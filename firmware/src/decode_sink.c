/*
 * Session sink -> pde_sl streaming decoder.
 */
#include "fw/decode_sink.h"
#include "fw/status.h"

#include <stdlib.h>
#include <string.h>

void fw_decode_sink_init(fw_decode_sink *s, int width, int height, int bit_depth,
                         int proj_width, int proj_height, uint16_t *white)
{
    memset(s, 0, sizeof *s);
    s->cfg.width = width;
    s->cfg.height = height;
    s->cfg.bit_depth = bit_depth;
    s->cfg.proj_width = proj_width;
    s->cfg.proj_height = proj_height;
    s->white_index = -1;
    s->white = white;
}

static int sink_begin(void *ctx, const pde_pattern *patterns, int n)
{
    fw_decode_sink *s = ctx;
    s->cfg.patterns = patterns;
    s->cfg.count = n;
    s->patterns = patterns;
    s->npatterns = n;
    int rc = pde_sl_check(&s->cfg);
    if (rc) {
        return rc;
    }
    size_t need = pde_sl_workspace_size(&s->cfg);
    if (s->ctx != NULL) {
        s->work = fw_ctx_scratch(s->ctx, FW_STAGE_SCAN, FW_CTX_DECODER, need);
        s->work_size = s->work != NULL ? need : 0;
        if (s->work == NULL) {
            return FW_ENOMEM;
        }
    } else if (need > s->work_size) {
        free(s->work);
        s->work = malloc(need);
        s->work_size = s->work != NULL ? need : 0;
        if (s->work == NULL) {
            return FW_ENOMEM;
        }
    }
    s->white_index = -1;
    s->damaged = 0;
    s->check.ctx = s->ctx;
    rc = fw_framecheck_begin(&s->check, patterns, n, s->cfg.width, s->cfg.height, s->cfg.bit_depth,
                             s->cfg.proj_width, s->cfg.proj_height);
    if (rc) {
        return rc;
    }
    rc = pde_sl_init(&s->dec, &s->cfg, s->work, s->work_size);
    const int nt = s->ctx != NULL ? s->ctx->pool.nthreads : 0;
    s->nbands = rc == 0 && nt > 1 && nt <= s->cfg.height ? nt : 0;
    for (int i = 0; i < s->nbands && rc == 0; i++) {
        rc = pde_sl_band_init(&s->dec, i, s->nbands, &s->bands[i]);
    }
    return rc;
}

/* one frame (or the finish) over the bands, on the pool */
typedef struct band_job {
    fw_decode_sink *s;
    const pde_sl_frame *frame;
    const pde_pattern *pattern;
    int32_t *x;
    uint16_t *mod;
    uint8_t *st, *level;
    int rc[FW_POOL_MAX_THREADS];
} band_job;

static void band_feed(void *arg, int i)
{
    band_job *j = arg;
    j->rc[i] = pde_sl_band_feed(&j->s->dec, &j->s->bands[i], j->frame, j->pattern);
}

static void band_finish(void *arg, int i)
{
    band_job *j = arg;
    j->rc[i] = pde_sl_band_fx_finish(&j->s->dec, &j->s->bands[i], j->x, j->mod, j->st, j->level);
}

static int first_error(const band_job *j, int n)
{
    for (int i = 0; i < n; i++) {
        if (j->rc[i]) {
            return j->rc[i];
        }
    }
    return 0;
}

int fw_decode_sink_finish(fw_decode_sink *s, int32_t *x_q16, uint16_t *modulation,
                          uint8_t *status, uint8_t *level)
{
    if (s->nbands == 0) {
        return pde_sl_fx_finish_levels(&s->dec, x_q16, modulation, status, level);
    }
    if (x_q16 == NULL) {
        return PDE_EINVAL;
    }
    band_job j = {s, NULL, NULL, x_q16, modulation, status, level, {0}};
    fw_pool_run(&s->ctx->pool, band_finish, &j, s->nbands);
    int rc = first_error(&j, s->nbands);
    return rc ? rc : pde_sl_band_merge(&s->dec, s->bands, s->nbands);
}

static void keep_white(fw_decode_sink *s, const hal_frame *f)
{
    if (f->format == HAL_PIX_Y16) {
        /* little-endian 16-bit rows: assembled bytewise, whatever the host */
        for (int y = 0; y < f->height; y++) {
            const uint8_t *row = f->data + (size_t)y * (size_t)f->stride;
            uint16_t *out = s->white + (size_t)y * (size_t)f->width;
            for (int x = 0; x < f->width; x++) {
                out[x] = (uint16_t)(row[2 * x] | row[2 * x + 1] << 8);
            }
        }
        return;
    }
    for (int y = 0; y < f->height; y++) {
        for (int x = 0; x < f->width; x++) {
            s->white[(size_t)y * (size_t)f->width + (size_t)x] = hal_frame_pixel(f, x, y);
        }
    }
}

static int sink_feed(void *ctx, const hal_frame *f, int k)
{
    fw_decode_sink *s = ctx;
    pde_sl_frame sf = {
        .data = f->data, .size = f->size, .width = f->width, .height = f->height,
        .stride = f->stride, .format = (pde_sl_pixfmt)f->format, .bit_depth = f->bit_depth,
    };
    /* a frame the decoder passes over may come without samples: nothing to check */
    const bool reads = f->data != NULL && pde_sl_reads(&s->dec, k);
    if (reads && fw_frame_damaged(f, NULL, NULL)) {
        s->damaged++;
        return FW_EDAMAGED; /* not fed: the session shows pattern k again */
    }
    int rc;
    if (s->nbands > 0) {
        band_job j = {s, &sf, &s->patterns[k], NULL, NULL, NULL, NULL, {0}};
        fw_pool_run(&s->ctx->pool, band_feed, &j, s->nbands);
        rc = first_error(&j, s->nbands); /* the checks are the same for every band */
    } else {
        rc = pde_sl_feed(&s->dec, &sf, &s->patterns[k]);
    }
    if (rc == 0 && reads) {
        fw_framecheck_add(&s->check, f, k);
    }
    if (rc == 0 && s->white != NULL && s->patterns[k].kind == PDE_PATTERN_WHITE &&
        f->width == s->cfg.width && f->height == s->cfg.height) {
        keep_white(s, f);
        s->white_index = k;
    }
    return rc;
}

static bool sink_reads(void *ctx, int k)
{
    return pde_sl_reads(&((fw_decode_sink *)ctx)->dec, k);
}

fw_sink fw_decode_sink_ops(fw_decode_sink *s)
{
    fw_sink k = {sink_begin, sink_feed, s, sink_reads};
    return k;
}

void fw_decode_sink_free(fw_decode_sink *s)
{
    if (s->ctx == NULL) {
        free(s->work);
    }
    s->work = NULL;
    s->work_size = 0;
    fw_framecheck_free(&s->check);
}
