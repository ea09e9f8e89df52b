/*
 * "v4l2emu:SCENE[,sim options][,emulator options]": the simulator's frames through the
 * production V4L2 backend (hal/v4l2.h) and the emulated driver (sim/v4l2emu.h). The
 * simulator's options (seed, noise, latency, faults of sim/fault.h ...) are those of
 * "sim:"; the emulator's (fmt=, grant=, and the driver faults drop, buferr, short, eintr,
 * eagain, pollerr, eio, unplug) are taken first, so a key the two share means the
 * driver's fault here. The same scene and options give the frames of "sim:", so the
 * same figures.
 *
 * Its projector is the simulator's, but reports the blank a pattern goes out at, as a
 * display's vsync or page-flip event does, not when the light reaches the scene: the
 * latency between the two (the sim's latency=N frames) is what
 * `woundscan calibrate-latency` measures.
 */
#include "hal/backend.h"
#include "hal/capture.h"
#include "hal/v4l2.h"
#include "sim/simhal.h"
#include "sim/util.h"
#include "sim/v4l2emu.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct emu_state {
    hal_device sim;             /* the "sim:" device underneath */
    const hal_backend *sim_backend;
    sim_v4l2emu emu;
    hal_v4l2 v4l2;
} emu_state;

static const sim_device *sim_of(const emu_state *st)
{
    return st->sim.projector.ctx; /* the simulator's projector context is its device */
}

static int vs_load(void *ctx, const pde_pattern *p, int n)
{
    emu_state *st = ctx;
    return st->sim.projector.ops->load(st->sim.projector.ctx, p, n);
}

static int vs_show(void *ctx, int k)
{
    emu_state *st = ctx;
    return st->sim.projector.ops->show(st->sim.projector.ctx, k);
}

static int vs_blank(void *ctx)
{
    emu_state *st = ctx;
    return st->sim.projector.ops->blank(st->sim.projector.ctx);
}

static int vs_shown_at(void *ctx, int k, int64_t *t_us)
{
    emu_state *st = ctx;
    int64_t t;
    int rc = st->sim.projector.ops->shown_at(st->sim.projector.ctx, k, &t);
    if (rc == 0) {
        const sim_device *d = sim_of(st);
        *t_us = t - (int64_t)d->knobs.latency_frames * d->frame_period_us;
    }
    return rc;
}

static void vs_close(void *ctx)
{
    emu_state *st = ctx;
    st->sim.projector.ops->close(st->sim.projector.ctx);
}

static const hal_projector_ops vsync_projector_ops = {vs_load, vs_show, vs_blank, vs_shown_at, vs_close};

static int emu_open(const char *arg, hal_device *dev, char *err, size_t errlen)
{
    char buf[1024], simargs[1024] = "";
    if (arg[0] == '\0' || strlen(arg) >= sizeof buf) {
        sim_fail(err, errlen, "v4l2emu: expected v4l2emu:SCENE[,sim options][,fmt=...][,FAULT=@K|%%N]");
        return HAL_EINVAL;
    }
    const hal_backend *simb = hal_backend_find("sim");
    if (simb == NULL) {
        sim_fail(err, errlen, "v4l2emu: this build has no simulator");
        return HAL_ENODEV;
    }
    snprintf(buf, sizeof buf, "%s", arg);
    sim_v4l2emu_config cfg;
    sim_v4l2emu_config_none(&cfg);
    char *save = NULL;
    for (char *tok = strtok_r(buf, ",", &save); tok != NULL; tok = strtok_r(NULL, ",", &save)) {
        int r = simargs[0] == '\0' ? 0 : sim_v4l2emu_option(&cfg, tok, err, errlen);
        if (r < 0) {
            return HAL_EINVAL;
        }
        if (r == 0) {
            size_t used = strlen(simargs);
            snprintf(simargs + used, sizeof simargs - used, "%s%s", used ? "," : "", tok);
        }
    }
    emu_state *st = calloc(1, sizeof *st);
    if (st == NULL) {
        return HAL_ENOMEM;
    }
    char inner[512];
    int rc = simb->open(simargs, &st->sim, inner, sizeof inner);
    if (rc != 0) {
        free(st);
        sim_fail(err, errlen, "v4l2emu: %s", strncmp(inner, "sim: ", 5) == 0 ? inner + 5 : inner);
        return rc;
    }
    st->sim_backend = simb;
    const hal_capture *cap = st->sim.capture;
    sim_v4l2emu_init(&st->emu, st->sim.camera, cap->width, cap->height, cap->bit_depth, &cfg);
    hal_v4l2_init(&st->v4l2, SIM_V4L2EMU_PATH);
    st->v4l2.sys = sim_v4l2emu_sys(&st->emu);
    st->v4l2.black_level = st->sim.black_level;
    *dev = st->sim;
    dev->camera.ops = &hal_v4l2_ops;
    dev->camera.ctx = &st->v4l2;
    dev->projector.ops = &vsync_projector_ops;
    dev->projector.ctx = st;
    dev->backend_state = st;
    return 0;
}

static void emu_close(hal_device *dev)
{
    emu_state *st = dev->backend_state;
    if (st == NULL) {
        return;
    }
    hal_v4l2_ops.close(&st->v4l2);
    sim_v4l2emu_free(&st->emu);
    st->sim_backend->close(&st->sim);
    free(st);
    dev->backend_state = NULL;
}

static const hal_backend g_emu_backend;

const sim_v4l2emu *sim_v4l2emu_of(const struct hal_backend *backend, const struct hal_device *dev)
{
    const emu_state *st = backend == &g_emu_backend && dev != NULL ? dev->backend_state : NULL;
    return st != NULL ? &st->emu : NULL;
}

static const hal_backend g_emu_backend = {
    "v4l2emu",
    "v4l2emu:SCENE[,sim options][,fmt=GREY|Y10|Y12|Y16|Y10P|Y12P|YUYV[+...]][,grant=N]"
    "[,drop|buferr|short|eintr|eagain|pollerr|eio|unplug=@K|%N]",
    emu_open, emu_close};

__attribute__((constructor)) static void emu_backend_register(void)
{
    hal_backend_register(&g_emu_backend);
}
