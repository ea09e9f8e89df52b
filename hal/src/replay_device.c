/*
 * The "replay" device: a recorded capture played through the HAL as camera + projector.
 * The camera is the replay backend (hal/capture.h); the projector only records which
 * pattern it was asked to show and when, since the frames already hold the light.
 */
#include "hal/backend.h"
#include "hal/capture.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct replay_projector {
    int count;
    int shown;                       /* last pattern shown, -1 when blank */
    int64_t shown_at[HAL_CAPTURE_MAX_FRAMES];
} replay_projector;

typedef struct replay_device {
    hal_capture cap;
    hal_replay cam;
    replay_projector proj;
    pde_pattern patterns[HAL_CAPTURE_MAX_FRAMES];
} replay_device;

static int64_t now_us(void)
{
    return hal_clock_monotonic_ops.now_us(NULL);
}

static int proj_load(void *ctx, const pde_pattern *patterns, int count)
{
    replay_projector *p = ctx;
    (void)patterns;
    if (count < 1 || count > HAL_CAPTURE_MAX_FRAMES) {
        return HAL_EINVAL;
    }
    p->count = count;
    p->shown = -1;
    for (int i = 0; i < count; i++) {
        p->shown_at[i] = -1;
    }
    return 0;
}

static int proj_show(void *ctx, int k)
{
    replay_projector *p = ctx;
    if (k < 0 || k >= p->count) {
        return HAL_EINVAL;
    }
    p->shown = k;
    p->shown_at[k] = now_us();
    return 0;
}

static int proj_blank(void *ctx)
{
    ((replay_projector *)ctx)->shown = -1;
    return 0;
}

static int proj_shown_at(void *ctx, int k, int64_t *t_us)
{
    replay_projector *p = ctx;
    if (k < 0 || k >= p->count || p->shown_at[k] < 0) {
        return HAL_ESTATE;
    }
    *t_us = p->shown_at[k];
    return 0;
}

static void proj_close(void *ctx)
{
    (void)ctx;
}

static const hal_projector_ops replay_projector_ops = {
    proj_load, proj_show, proj_blank, proj_shown_at, proj_close,
};

static int replay_open(const char *arg, hal_device *dev, char *err, size_t errlen)
{
    if (arg == NULL || arg[0] == '\0') {
        snprintf(err, errlen, "replay: name a capture directory (replay:DIR)");
        return HAL_EINVAL;
    }
    replay_device *d = calloc(1, sizeof *d);
    if (d == NULL) {
        snprintf(err, errlen, "replay: out of memory");
        return HAL_ENOMEM;
    }
    hal_capture_init(&d->cap);
    int rc = hal_capture_read(arg, &d->cap, err, errlen);
    if (rc) {
        hal_capture_free(&d->cap);
        free(d);
        return rc;
    }
    for (int k = 0; k < d->cap.nframes; k++) {
        d->patterns[k] = d->cap.frames[k].pattern;
    }
    hal_replay_init(&d->cam, &d->cap);
    hal_camera_format want = {d->cap.width, d->cap.height, HAL_PIX_Y16, d->cap.bit_depth};
    rc = hal_replay_ops.open(&d->cam, &want);
    if (rc) {
        snprintf(err, errlen, "replay: %s: %s", arg, d->cam.err[0] ? d->cam.err : hal_strerror(rc));
        hal_capture_free(&d->cap);
        free(d);
        return rc;
    }
    dev->camera.ops = &hal_replay_ops;
    dev->camera.ctx = &d->cam;
    dev->projector.ops = &replay_projector_ops;
    dev->projector.ctx = &d->proj;
    dev->clock.ops = &hal_clock_monotonic_ops;
    dev->clock.ctx = NULL;
    dev->patterns = d->patterns;
    dev->npatterns = d->cap.nframes;
    dev->rig = &d->cap.rig;
    dev->black_level = d->cap.black_level;
    dev->capture = &d->cap;
    dev->backend_state = d;
    return 0;
}

static void replay_close(hal_device *dev)
{
    replay_device *d = dev->backend_state;
    if (d == NULL) {
        return;
    }
    hal_replay_ops.close(&d->cam);
    hal_capture_free(&d->cap);
    free(d);
    memset(dev, 0, sizeof *dev);
}

static const hal_backend replay_backend = {
    "replay", "replay:CAPTURE_DIR  a recorded capture, frames in capture order",
    replay_open, replay_close,
};

__attribute__((constructor)) static void register_replay(void)
{
    hal_backend_register(&replay_backend);
}
