/*
 * The persistent context: buffers by slot, grown and kept; the triangulator cached per
 * calibration.
 */
#include "fw/ctx.h"
#include "fw/status.h"

#include <stdlib.h>
#include <string.h>
#ifdef __linux__
#include <sys/mman.h>
#endif

/* 64-byte aligned memory for a slot. A large buffer (a full-image array, a solver's
 * workspace) is asked for in transparent huge pages where Linux offers them: its first
 * use then takes one page fault per 2 MiB instead of one per 4 KiB, which is most of a
 * one-shot measurement's system time (docs/results.md "Speed"). */
static void *slot_alloc(size_t bytes, size_t *got)
{
    const size_t huge = (size_t)2 << 20;
    if (bytes >= 2 * huge) {
        size_t n = (bytes + huge - 1) / huge * huge;
        void *p = NULL;
        if (posix_memalign(&p, huge, n) != 0) {
            return NULL;
        }
#if defined(__linux__) && defined(MADV_HUGEPAGE)
        (void)madvise(p, n, MADV_HUGEPAGE); /* advice: failure leaves small pages */
#endif
        *got = n;
        return p;
    }
    size_t n = (bytes + 63) / 64 * 64;
    void *p = aligned_alloc(64, n);
    *got = p != NULL ? n : 0;
    return p;
}

fw_ctx *fw_ctx_new(void)
{
    fw_ctx *c = malloc(sizeof *c);
    if (c != NULL) {
        fw_ctx_init(c);
    }
    return c;
}

void fw_ctx_delete(fw_ctx *c)
{
    if (c != NULL) {
        fw_ctx_release(c);
        free(c);
    }
}

void fw_ctx_init(fw_ctx *c)
{
    memset(c, 0, sizeof *c);
}

int fw_ctx_threads(fw_ctx *c, int n)
{
    n = n < 1 ? 1 : n;
    if (n > FW_POOL_MAX_THREADS) {
        return FW_EINVAL;
    }
    if ((c->pool.nthreads == 0 ? 1 : c->pool.nthreads) == n) {
        return 0;
    }
    fw_pool_stop(&c->pool);
    return n > 1 ? fw_pool_start(&c->pool, n) : 0;
}

void fw_ctx_release(fw_ctx *c)
{
    fw_pool_stop(&c->pool);
    for (int k = 0; k < FW_CTX_NSLOTS; k++) {
        free(c->buf[k].p);
    }
    free(c->tri_work);
    fw_ctx_init(c);
}

void *fw_ctx_buf(fw_ctx *c, int slot, size_t bytes)
{
    bool fresh;
    return fw_ctx_buf_fresh(c, slot, bytes, &fresh);
}

void *fw_ctx_buf_fresh(fw_ctx *c, int slot, size_t bytes, bool *fresh)
{
    *fresh = false;
    if (slot < 0 || slot >= FW_CTX_NSLOTS) {
        return NULL;
    }
    if (bytes == 0) {
        bytes = 1;
    }
    if (c->buf[slot].p != NULL && c->buf[slot].bytes >= bytes) {
        return c->buf[slot].p;
    }
    *fresh = true;
    free(c->buf[slot].p);
    size_t got = 0;
    c->buf[slot].p = slot_alloc(bytes, &got);
    c->buf[slot].bytes = c->buf[slot].p != NULL ? got : 0;
    return c->buf[slot].p;
}

void *fw_ctx_scratch_fresh(fw_ctx *c, int stage, int slot, size_t bytes, bool *fresh)
{
    *fresh = false;
    if (slot < 0 || slot >= FW_CTX_NSLOTS || stage <= FW_STAGE_NONE || stage >= FW_STAGE_COUNT) {
        return NULL;
    }
    if (c->owner[slot] != FW_STAGE_NONE && c->owner[slot] != stage) {
        c->clashes++;
        c->clash_slot = slot;
        c->clash_stage = stage;
        c->clash_owner = c->owner[slot];
        return NULL;
    }
    void *p = fw_ctx_buf_fresh(c, slot, bytes, fresh);
    if (p != NULL) {
        c->owner[slot] = stage;
    }
    return p;
}

void *fw_ctx_scratch(fw_ctx *c, int stage, int slot, size_t bytes)
{
    bool fresh;
    return fw_ctx_scratch_fresh(c, stage, slot, bytes, &fresh);
}

void fw_ctx_end(fw_ctx *c, int stage)
{
    for (int k = 0; k < FW_CTX_NSLOTS; k++) {
        if (c->owner[k] == stage) {
            c->owner[k] = FW_STAGE_NONE;
        }
    }
}

size_t fw_ctx_bytes(const fw_ctx *c, int slot)
{
    return slot >= 0 && slot < FW_CTX_NSLOTS ? c->buf[slot].bytes : 0;
}

void *fw_ctx_take(fw_ctx *c, int slot)
{
    if (slot < 0 || slot >= FW_CTX_NSLOTS) {
        return NULL;
    }
    c->owner[slot] = FW_STAGE_NONE;
    void *p = c->buf[slot].p;
    if (slot == FW_CTX_LID_X || slot == FW_CTX_LID_Y || slot == FW_CTX_LID_Z) {
        c->lid_box_valid = false;
    }
    c->buf[slot].p = NULL;
    c->buf[slot].bytes = 0;
    return p;
}

int fw_ctx_tri(fw_ctx *c, const pde_rig *rig, const pde_tri **tri)
{
    /* a byte-wise comparison: a false miss only rebuilds what was cached */
    if (c->tri_ready && memcmp(&c->tri_rig, rig, sizeof *rig) == 0) {
        *tri = &c->tri;
        return 0;
    }
    c->tri_ready = false;
    int rc = pde_rig_check(rig);
    if (rc) {
        return rc;
    }
    size_t need = pde_tri_workspace_size(rig);
    if (need > c->tri_bytes && c->one_shot && c->buf[FW_CTX_DECODER].bytes >= need) {
        free(c->tri_work);
        c->tri_bytes = c->buf[FW_CTX_DECODER].bytes;
        c->tri_work = fw_ctx_take(c, FW_CTX_DECODER); /* the decode is done (fw/ctx.h) */
    } else if (need > c->tri_bytes) {
        free(c->tri_work);
        size_t got = 0;
        c->tri_work = slot_alloc(need, &got);
        c->tri_bytes = c->tri_work != NULL ? got : 0;
        if (c->tri_work == NULL) {
            return FW_ENOMEM;
        }
    }
    rc = pde_tri_init(&c->tri, rig, c->tri_work, c->tri_bytes);
    if (rc) {
        return rc;
    }
    memcpy(&c->tri_rig, rig, sizeof *rig);
    c->tri_ready = true;
    *tri = &c->tri;
    return 0;
}
