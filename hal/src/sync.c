/*
 * Projector-to-camera sync by time (hal/sync.h).
 */
#include "hal/sync.h"

#include <string.h>

void hal_sync_init(hal_sync *s, hal_camera camera, hal_projector projector, int64_t latency_us)
{
    memset(s, 0, sizeof *s);
    s->camera = camera;
    s->projector = projector;
    s->latency_us = latency_us > 0 ? latency_us : 0;
    s->current = -1;
    s->previous = -1;
}

/* ---- camera ---------------------------------------------------------------------------- */

static int c_open(void *ctx, hal_camera_format *want)
{
    hal_sync *s = ctx;
    return s->camera.ops->open(s->camera.ctx, want);
}

static int c_set_exposure(void *ctx, uint32_t exposure_us, float gain)
{
    hal_sync *s = ctx;
    return s->camera.ops->set_exposure(s->camera.ctx, exposure_us, gain);
}

static int c_start(void *ctx, int nbuffers)
{
    hal_sync *s = ctx;
    return s->camera.ops->start(s->camera.ctx, nbuffers);
}

static int c_dequeue(void *ctx, hal_frame *frame, int timeout_ms)
{
    hal_sync *s = ctx;
    int rc = s->camera.ops->dequeue(s->camera.ctx, frame, timeout_ms);
    if (rc != 0 || frame->pattern_index != HAL_PATTERN_UNKNOWN) {
        return rc;
    }
    int k = HAL_SYNC_EARLIER;
    int64_t t = 0;
    if (s->current >= 0 && s->projector.ops->shown_at(s->projector.ctx, s->current, &t) == 0 &&
        frame->timestamp_us >= t + s->latency_us) {
        k = s->current;
    } else if (s->current >= 0 && s->previous >= 0) {
        k = s->previous;
    }
    frame->pattern_index = k;
    s->assigned++;
    return 0;
}

static int c_requeue(void *ctx, const hal_frame *frame)
{
    hal_sync *s = ctx;
    return s->camera.ops->requeue(s->camera.ctx, frame);
}

static int c_stop(void *ctx)
{
    hal_sync *s = ctx;
    return s->camera.ops->stop(s->camera.ctx);
}

static void c_close(void *ctx)
{
    hal_sync *s = ctx;
    s->camera.ops->close(s->camera.ctx);
}

static const char *c_why(void *ctx)
{
    hal_sync *s = ctx;
    return s->camera.ops->why != NULL ? s->camera.ops->why(s->camera.ctx) : NULL;
}

static int c_set_unread(void *ctx, bool unread)
{
    hal_sync *s = ctx;
    return s->camera.ops->set_unread != NULL ? s->camera.ops->set_unread(s->camera.ctx, unread) : 0;
}

const hal_camera_ops hal_sync_camera_ops = {c_open, c_set_exposure, c_start, c_dequeue,
                                            c_requeue, c_stop, c_close, c_why, c_set_unread};

/* ---- projector ------------------------------------------------------------------------- */

static int p_load(void *ctx, const pde_pattern *patterns, int count)
{
    hal_sync *s = ctx;
    s->current = s->previous = -1;
    return s->projector.ops->load(s->projector.ctx, patterns, count);
}

static int p_show(void *ctx, int k)
{
    hal_sync *s = ctx;
    int rc = s->projector.ops->show(s->projector.ctx, k);
    if (rc == 0 && k != s->current) {
        s->previous = s->current;
        s->current = k;
    }
    return rc;
}

static int p_blank(void *ctx)
{
    hal_sync *s = ctx;
    int rc = s->projector.ops->blank(s->projector.ctx);
    if (rc == 0) {
        s->previous = s->current;
        s->current = -1;
    }
    return rc;
}

static int p_shown_at(void *ctx, int k, int64_t *t_us)
{
    hal_sync *s = ctx;
    return s->projector.ops->shown_at(s->projector.ctx, k, t_us);
}

static void p_close(void *ctx)
{
    hal_sync *s = ctx;
    s->projector.ops->close(s->projector.ctx);
}

const hal_projector_ops hal_sync_projector_ops = {p_load, p_show, p_blank, p_shown_at, p_close};

hal_camera hal_sync_camera(hal_sync *s)
{
    hal_camera c = {&hal_sync_camera_ops, s};
    return c;
}

hal_projector hal_sync_projector(hal_sync *s)
{
    hal_projector p = {&hal_sync_projector_ops, s};
    return p;
}
