/*
 * The streaming decoder as a session sink: each frame the camera lends is fed to
 * pde_sl in place and handed straight back, so a capture never needs more than the
 * camera's own buffers. The workspace is allocated once per sink (the device's Linux
 * build allocates at start-up; nothing per frame).
 */
#ifndef WOUNDSCAN_FW_DECODE_SINK_H
#define WOUNDSCAN_FW_DECODE_SINK_H

#include "fw/ctx.h"
#include "fw/framecheck.h"
#include "fw/session.h"
#include "pdecore/sl.h"

typedef struct fw_decode_sink {
    pde_sl_config cfg;
    pde_sl_decoder dec;
    void *work;
    size_t work_size;
    /* where the white reference frame's values go (width * height, owned by the
     * caller), for the report's picture and the automatic margin; NULL: not kept */
    uint16_t *white;
    int white_index;
    /* the pattern set given to begin (owned by the caller) */
    const pde_pattern *patterns;
    int npatterns;
    /* when not NULL, the workspace is this context's (slot FW_CTX_DECODER), kept after
     * fw_decode_sink_free; set after fw_decode_sink_init */
    fw_ctx *ctx;
    /* with a context whose pool has n > 1 threads: the capture in n bands of rows, each
     * frame fed to them on the pool (0: one decoder, this thread) */
    int nbands;
    pde_sl_band bands[FW_POOL_MAX_THREADS];
    /* the capture's own checks (fw/framecheck.h): a frame with a damaged band is refused
     * with FW_EDAMAGED before the decoder sees it (the session shows its pattern again);
     * every accepted frame is recorded for fw_scan_run's diagnosis */
    fw_framecheck check;
    int damaged;            /* frames refused as damaged, this sequence */
} fw_decode_sink;

/* Prepares a sink for frames of width x height at bit_depth, for a projector of
 * proj_width x proj_height. white: where to keep the white frame, or NULL. The decoder's
 * workspace is allocated at the first begin. */
void fw_decode_sink_init(fw_decode_sink *s, int width, int height, int bit_depth,
                         int proj_width, int proj_height, uint16_t *white);

/* The fw_sink that feeds this decoder. */
fw_sink fw_decode_sink_ops(fw_decode_sink *s);

/* The decoder's integer finish with levels (pde_sl_fx_finish_levels), over the bands on
 * the context's pool when the sink decodes in bands (then merged: the same outputs,
 * counts and verdict). Returns as pde_sl_fx_finish_levels. */
int fw_decode_sink_finish(fw_decode_sink *s, int32_t *x_q16, uint16_t *modulation,
                          uint8_t *status, uint8_t *level);

void fw_decode_sink_free(fw_decode_sink *s);

#endif
