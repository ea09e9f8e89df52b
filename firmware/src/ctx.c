/*
 * The persistent context: buffers by slot, grown and kept; the triangulator cached per
 * calibration.
 */
#include "fw/ctx.h"

#include <stdlib.h>
#include <string.h>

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

void fw_ctx_release(fw_ctx *c)
{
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
    size_t n = (bytes + 63) / 64 * 64;
    c->buf[slot].p = aligned_alloc(64, n);
    c->buf[slot].bytes = c->buf[slot].p != NULL ? n : 0;
    return c->buf[slot].p;
}

void *fw_ctx_take(fw_ctx *c, int slot)
{
    if (slot < 0 || slot >= FW_CTX_NSLOTS) {
        return NULL;
    }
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
    size_t need = 0;
    int rc = pde_tri_workspace_size(rig, &need);
    if (rc) {
        return rc;
    }
    if (need > c->tri_bytes) {
        free(c->tri_work);
        size_t n = (need + 63) / 64 * 64;
        c->tri_work = aligned_alloc(64, n);
        c->tri_bytes = c->tri_work != NULL ? n : 0;
        if (c->tri_work == NULL) {
            return -12;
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
