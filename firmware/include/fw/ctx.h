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
 * fw_measure_in with the same context, or fw_ctx_delete.
 *
 * The contract: once a context has served one measurement of a device's captures, a
 * scan and a measurement in it call no allocator, from the frames the device lends to
 * the finished report struct (file I/O and text output aside; tests/firmware/
 * test_memory.c counts malloc & co. over a second and a third measurement). The stages
 * take their scratch with fw_ctx_scratch under their own enum fw_stage and give it back
 * with fw_ctx_end; a slot a live stage holds is refused to any other (c->clashes), so
 * no stage can read scratch another still relies on. The one-shot calls
 * (fw_scan_run, fw_measure) use a private context and hand its arrays over to the
 * result, which then owns them. A context serves one thread at a time.
 */
#ifndef WOUNDSCAN_FW_CTX_H
#define WOUNDSCAN_FW_CTX_H

#include <stdbool.h>
#include <stddef.h>

#include "fw/pool.h"
#include "pdecore/camera.h"
#include "pdecore/tri.h"

/* Buffer slots. A slot's content is not kept between the calls that use it (except
 * where the owner says so: the scan's arrays, the measurement's outputs). */
enum fw_ctx_slot {
    /* the scan (fw_scan_run_in): stage FW_STAGE_SCAN, until the next scan */
    FW_CTX_SCAN_X, FW_CTX_SCAN_Y, FW_CTX_SCAN_Z, FW_CTX_SCAN_SIGMA, FW_CTX_SCAN_XQ16,
    FW_CTX_SCAN_MOD, FW_CTX_SCAN_STATUS, FW_CTX_SCAN_WHITE, FW_CTX_DECODER,
    FW_CTX_SCAN_LEVEL,
    FW_CTX_SCAN_CHECK,   /* the decode sink's frame checks (fw/framecheck.h) */
    /* the measurement's outputs and what its stages hand on (fw_measure_in): stage
     * FW_STAGE_MEASURE, until the next measurement */
    FW_CTX_LID_X, FW_CTX_LID_Y, FW_CTX_LID_Z, FW_CTX_MASK, FW_CTX_GAP, FW_CTX_RAW,
    FW_CTX_MARGIN, FW_CTX_MARGIN_XY,
    /* the stages' scratch: each stage's own while it runs */
    FW_CTX_SOLVER, FW_CTX_SOLVER2, FW_CTX_WINDOW, FW_CTX_MODEL, FW_CTX_MODEL_OBJ,
    FW_CTX_LIFT, FW_CTX_COEF,
    /* the outline's check against the scanned edge (fw_measure_in): the edge and the
     * outline pulled onto it (FW_STAGE_MEASURE), the bed kept while the pulled outline is
     * measured (its own stage's) */
    FW_CTX_EDGE, FW_CTX_PULLED, FW_CTX_BED_SAVE,
    FW_CTX_NSLOTS
};

/* The stages that hold slots. A slot belongs to one live stage at a time: a stage takes
 * it with fw_ctx_scratch and gives it back with fw_ctx_end; another stage asking for it
 * meanwhile is refused (and the clash recorded), so that no stage reads scratch that a
 * stage still running relies on. */
enum fw_stage {
    FW_STAGE_NONE = 0,
    FW_STAGE_SCAN,      /* the scan's arrays and the decoder */
    FW_STAGE_MEASURE,   /* the measurement's outputs and hand-overs */
    FW_STAGE_FILL,      /* hole filling */
    FW_STAGE_MARGIN,    /* the automatic margin */
    FW_STAGE_MASKS,     /* the margin's masks */
    FW_STAGE_SMOOTH,    /* the bed's smoothing */
    FW_STAGE_LID,       /* the lid */
    FW_STAGE_METRICS,   /* pde_wound_measure */
    FW_STAGE_MODEL,     /* the PDE model */
    FW_STAGE_RECORD,    /* the record and its check */
    FW_STAGE_EDGE,      /* the outline's check: the bed kept while the pulled outline is measured */
    FW_STAGE_COUNT
};

typedef struct fw_ctx {
    struct { void *p; size_t bytes; } buf[FW_CTX_NSLOTS];
    int owner[FW_CTX_NSLOTS];   /* enum fw_stage holding each slot (FW_STAGE_NONE: free) */
    /* refused requests (fw_ctx_scratch), and the last one's slot, stage and owner */
    int clashes, clash_slot, clash_stage, clash_owner;
    /* the triangulator of tri_rig, valid when tri_ready (its workspace is tri_work) */
    pde_tri tri;
    pde_rig tri_rig;
    void *tri_work;
    size_t tri_bytes;
    bool tri_ready;
    /* a context for one scan, released after it (fw_scan_run sets it): the scan sizes the
     * decoder's workspace (FW_CTX_DECODER) for the triangulator too, and fw_ctx_tri,
     * called when the decode is done, takes that workspace, already faulted in, for the
     * triangulator instead of fresh memory (a one-shot process touches 14-16 MB less) */
    bool one_shot;
    /* the box of the lid arrays (FW_CTX_LID_*) the last measurement wrote; outside it
     * they hold NaN (valid when lid_box_valid) */
    int lid_box[4];
    bool lid_box_valid;
    /* the worker threads of the scan's decoder (fw_ctx_threads; pool.nthreads 0: none) */
    fw_pool pool;
} fw_ctx;

/* The context's pool with n threads (the caller's included; n <= 1: none): started on
 * the first call, restarted only when n changes, stopped by fw_ctx_release. The scan
 * decodes its capture in n bands of rows on it (pdecore/sl.h's band API); the outputs
 * are the same for any n. Returns 0, FW_EINVAL for n above FW_POOL_MAX_THREADS,
 * FW_ENOMEM when a thread cannot be created (the context then has none). */
int fw_ctx_threads(fw_ctx *c, int n);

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

/* Stage scratch: slot `slot` for stage `stage` (fw_ctx_buf's buffer), which holds it
 * until fw_ctx_end(c, stage). NULL when another live stage holds it (c->clashes counts
 * that, c->clash_* say who) or when out of memory. */
void *fw_ctx_scratch(fw_ctx *c, int stage, int slot, size_t bytes);

/* The same, and *fresh as fw_ctx_buf_fresh. */
void *fw_ctx_scratch_fresh(fw_ctx *c, int stage, int slot, size_t bytes, bool *fresh);

/* Stage `stage` has ended: the slots it held are free for other stages (their content
 * is kept). */
void fw_ctx_end(fw_ctx *c, int stage);

/* The bytes slot `slot` holds now (0: nothing). */
size_t fw_ctx_bytes(const fw_ctx *c, int slot);

/* Hands slot `slot`'s buffer over to the caller (to free()) and forgets it. */
void *fw_ctx_take(fw_ctx *c, int slot);

/* The triangulator for rig: the cached one when the rig is the same as last time, else
 * built now (pde_tri_init); in a one-shot context (c->one_shot) in the decoder's
 * workspace when that is large enough (the decoder's state is gone then: call it only
 * once the decode is finished). Returns 0 or the codes of pde_rig_check /
 * pde_tri_init, or FW_ENOMEM (fw/status.h). */
int fw_ctx_tri(fw_ctx *c, const pde_rig *rig, const pde_tri **tri);

#endif
