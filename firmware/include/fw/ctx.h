/*
 * The firmware's persistent context: the memory a device allocates once (at start-up,
 * or once per calibration) and reuses for every measurement, so that a measurement
 * allocates and faults in nothing. It holds
 *  - buffers by slot (FW_CTX_*): the scan's per-pixel arrays, the decoder's workspace,
 *    the measurement's full-image arrays and the solvers' workspaces; each grows to the
 *    largest size asked for and is then kept;
 *  - the triangulator (pdecore/tri) and its rays and column surfaces, built once per
 *    calibration and reused while the rig is the same.
 *
 * Usage (a device's steady state):
 *     fw_ctx *c = fw_ctx_new();
 *     for each scan:
 *         fw_scan s;  fw_measurement m;
 *         fw_scan_run_in(c, dev, NULL, &s, err, n);     s's arrays belong to c
 *         fw_measure_in(c, &s, meta, NULL, &m, err, n); m's arrays belong to c
 *         ... report ...
 *         fw_measurement_free(&m); fw_scan_free(&s);    free only what is theirs
 *     fw_ctx_delete(c);
 * A scan's and a measurement's arrays stay valid until the next fw_scan_run_in or
 * fw_measure_in with the same context, or fw_ctx_delete. The one-shot calls
 * (fw_scan_run, fw_measure) use a private context and hand its arrays over to the
 * result, which then owns them. A context serves one thread at a time.
 */
#ifndef WOUNDSCAN_FW_CTX_H
#define WOUNDSCAN_FW_CTX_H

#include <stdbool.h>
#include <stddef.h>

#include "pdecore/camera.h"
#include "pdecore/tri.h"

/* Buffer slots. A slot's content is not kept between the calls that use it (except
 * where the owner says so: the scan's arrays, the measurement's outputs). */
enum fw_ctx_slot {
    /* the scan (fw_scan_run_in) */
    FW_CTX_SCAN_X, FW_CTX_SCAN_Y, FW_CTX_SCAN_Z, FW_CTX_SCAN_SIGMA, FW_CTX_SCAN_XQ16,
    FW_CTX_SCAN_MOD, FW_CTX_SCAN_STATUS, FW_CTX_SCAN_WHITE, FW_CTX_DECODER, FW_CTX_SCAN_LEVEL,
    /* the measurement's outputs (fw_measure_in) */
    FW_CTX_LID_X, FW_CTX_LID_Y, FW_CTX_LID_Z, FW_CTX_MASK,
    /* the measurement's scratch */
    FW_CTX_RAW, FW_CTX_GAP, FW_CTX_LABEL, FW_CTX_FILL_LABEL, FW_CTX_FILL_QUEUE,
    FW_CTX_SOLVER, FW_CTX_SOLVER2, FW_CTX_WINDOW, FW_CTX_WINDOW2, FW_CTX_MODEL,
    FW_CTX_NSLOTS
};

typedef struct fw_ctx {
    struct { void *p; size_t bytes; } buf[FW_CTX_NSLOTS];
    /* the triangulator of tri_rig, valid when tri_ready (its workspace is tri_work) */
    pde_tri tri;
    pde_rig tri_rig;
    void *tri_work;
    size_t tri_bytes;
    bool tri_ready;
    /* the box of the lid arrays (FW_CTX_LID_*) the last measurement wrote; outside it
     * they hold NaN (valid when lid_box_valid) */
    int lid_box[4];
    bool lid_box_valid;
} fw_ctx;

/* A new, empty context (nothing is allocated until it is used), or NULL. */
fw_ctx *fw_ctx_new(void);

/* Frees the context and everything it holds (NULL: nothing). */
void fw_ctx_delete(fw_ctx *c);

/* An empty context in caller memory; fw_ctx_release frees what it holds. */
void fw_ctx_init(fw_ctx *c);
void fw_ctx_release(fw_ctx *c);

/* Slot `slot`'s buffer, at least `bytes` long (>= 1), aligned to 64 bytes; its content
 * is kept when it does not grow, unspecified otherwise. NULL when out of memory (the
 * slot then holds nothing). */
void *fw_ctx_buf(fw_ctx *c, int slot, size_t bytes);

/* fw_ctx_buf, and *fresh: whether the buffer was (re)allocated by this call. */
void *fw_ctx_buf_fresh(fw_ctx *c, int slot, size_t bytes, bool *fresh);

/* Hands slot `slot`'s buffer over to the caller (to free()) and forgets it. */
void *fw_ctx_take(fw_ctx *c, int slot);

/* The triangulator for rig: the cached one when the rig is the same as last time, else
 * built now (pde_tri_init). Returns 0 or the codes of pde_tri_workspace_size /
 * pde_tri_init (-12 when out of memory). */
int fw_ctx_tri(fw_ctx *c, const pde_rig *rig, const pde_tri **tri);

#endif
