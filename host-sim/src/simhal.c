/*
 * The simulated camera, projector and clock (see sim/simhal.h).
 */
#include "sim/simhal.h"
#include "sim/rng.h"
#include "sim/util.h"

#include "hal/capture.h"

#include <stdlib.h>
#include <string.h>

#define NOMINAL_EXPOSURE_US 4000u

int sim_device_init(sim_device *d, const sim_scene *sc, const sim_optics *optics, uint64_t seed,
                    char *err, size_t errlen)
{
    memset(d, 0, sizeof *d);
    d->sc = sc;
    d->optics = *optics;
    d->seed = seed;
    d->frame_period_us = 16667;
    d->exposure_us = NOMINAL_EXPOSURE_US;
    d->gain = 1.0f;
    d->commanded = -2;
    d->knobs.exposure_gain = 1.0;
    sim_motion_init(&d->motion, sim_rng_derive(seed, 7), optics->tremor_mm, optics->tremor_deg);
    d->hand_on = optics->tremor_rms_mm > 0 || optics->drift_mm_s > 0;
    sim_hand_init(&d->hand, sim_rng_derive(seed, 8), optics->tremor_rms_mm, optics->drift_mm_s);
    d->hand_t0 = -1;
    d->rend = sim_renderer_create(sc, optics, err, errlen);
    if (d->rend == NULL) {
        return -1;
    }
    size_t n = (size_t)sc->rig.camera.width * sc->rig.camera.height;
    d->scratch = malloc(sizeof(uint16_t) * n);
    if (d->scratch == NULL) {
        sim_renderer_destroy(d->rend);
        d->rend = NULL;
        return sim_fail(err, errlen, "sim device: out of memory");
    }
    for (int k = 0; k < SIM_MAX_PATTERNS; k++) {
        d->shown_at[k] = -1;
    }
    return 0;
}

static void free_buffers(sim_device *d)
{
    for (int i = 0; i < SIM_MAX_BUFFERS; i++) {
        free(d->buf[i]);
        d->buf[i] = NULL;
        d->lent[i] = false;
    }
    d->nbuffers = 0;
}

void sim_device_free(sim_device *d)
{
    free_buffers(d);
    free(d->scratch);
    sim_renderer_destroy(d->rend);
    memset(d, 0, sizeof *d);
}

void sim_device_set_knobs(sim_device *d, const sim_device_knobs *k)
{
    d->knobs = *k;
    if (!(d->knobs.exposure_gain > 0)) {
        d->knobs.exposure_gain = 1.0;
    }
}

hal_camera sim_device_camera(sim_device *d)
{
    hal_camera c = {&sim_camera_ops, d};
    return c;
}

hal_projector sim_device_projector(sim_device *d)
{
    hal_projector p = {&sim_projector_ops, d};
    return p;
}

hal_clock sim_device_clock(sim_device *d)
{
    hal_clock c = {&sim_clock_ops, d};
    return c;
}

/* ---- frame packing ---------------------------------------------------------------------- */

void sim_frame_pack(uint8_t *data, hal_pixfmt format, int width, int height, const uint16_t *px)
{
    size_t stride = hal_row_bytes(format, width);
    for (int y = 0; y < height; y++) {
        hal_pack_row(format, px + (size_t)y * width, width, data + (size_t)y * stride);
    }
}

/* ---- clock ------------------------------------------------------------------------------- */

static int64_t clock_now(void *ctx)
{
    return ((sim_device *)ctx)->now_us;
}

static void clock_sleep(void *ctx, int64_t us)
{
    if (us > 0) {
        ((sim_device *)ctx)->now_us += us;
    }
}

const hal_clock_ops sim_clock_ops = {clock_now, clock_sleep};

/* ---- projector ---------------------------------------------------------------------------- */

static int64_t next_blank(const sim_device *d, int64_t t)
{
    int64_t P = d->frame_period_us;
    return (t + P - 1) / P * P;
}

static void record_change(sim_device *d, int k, int64_t at)
{
    int i = d->nhistory % 64;
    d->history_k[i] = k;
    d->history_t[i] = at;
    d->nhistory++;
}

/* the image on the light path at time t (-1 dark), with the latency knob */
static int image_at(const sim_device *d, int64_t t)
{
    int64_t tt = t - (int64_t)d->knobs.latency_frames * d->frame_period_us;
    int k = -1;
    int from = d->nhistory > 64 ? d->nhistory - 64 : 0;
    for (int i = from; i < d->nhistory; i++) {
        if (d->history_t[i % 64] <= tt) {
            k = d->history_k[i % 64];
        }
    }
    return k;
}

static int proj_load(void *ctx, const pde_pattern *patterns, int count)
{
    sim_device *d = ctx;
    if (patterns == NULL || count < 1 || count > SIM_MAX_PATTERNS) {
        return HAL_EINVAL;
    }
    const pde_lens *pl = &d->sc->rig.projector;
    for (int k = 0; k < count; k++) {
        if (pde_pattern_check(&patterns[k], pl->width, pl->height) != 0) {
            return HAL_EINVAL;
        }
    }
    memcpy(d->patterns, patterns, sizeof(pde_pattern) * (size_t)count);
    d->npatterns = count;
    d->hand_t0 = -1;
    d->commanded = -2;
    d->nhistory = 0;
    for (int k = 0; k < SIM_MAX_PATTERNS; k++) {
        d->shown_at[k] = -1;
    }
    return 0;
}

static int proj_show(void *ctx, int k)
{
    sim_device *d = ctx;
    if (d->npatterns == 0) {
        return HAL_ESTATE;
    }
    if (k < 0 || k >= d->npatterns) {
        return HAL_EINVAL;
    }
    int64_t at = next_blank(d, d->now_us);
    d->commanded = k;
    d->commanded_at = at;
    d->shown_at[k] = at + (int64_t)d->knobs.latency_frames * d->frame_period_us;
    record_change(d, k, at);
    return 0;
}

static int proj_blank(void *ctx)
{
    sim_device *d = ctx;
    int64_t at = next_blank(d, d->now_us);
    d->commanded = -1;
    d->commanded_at = at;
    record_change(d, -1, at);
    return 0;
}

static int proj_shown_at(void *ctx, int k, int64_t *t_us)
{
    sim_device *d = ctx;
    if (k < 0 || k >= d->npatterns || t_us == NULL) {
        return HAL_EINVAL;
    }
    if (d->shown_at[k] < 0) {
        return HAL_ESTATE;
    }
    *t_us = d->shown_at[k];
    return 0;
}

static void proj_close(void *ctx)
{
    sim_device *d = ctx;
    d->npatterns = 0;
    d->commanded = -2;
}

const hal_projector_ops sim_projector_ops = {proj_load, proj_show, proj_blank, proj_shown_at, proj_close};

/* ---- camera ---------------------------------------------------------------------------------- */

static int cam_open(void *ctx, hal_camera_format *want)
{
    sim_device *d = ctx;
    if (d->cam_open) {
        return HAL_EBUSY;
    }
    if (want == NULL) {
        return HAL_EINVAL;
    }
    int bits = d->sc->sensor.bit_depth;
    hal_camera_format f;
    f.width = d->sc->rig.camera.width;
    f.height = d->sc->rig.camera.height;
    f.format = HAL_PIX_Y16;
    f.bit_depth = bits;
    if (want->format == HAL_PIX_Y8) {
        f.format = HAL_PIX_Y8;
        f.bit_depth = 8;
    } else if (want->format == HAL_PIX_Y10P && bits == 10) {
        f.format = HAL_PIX_Y10P;
    } else if (want->format == HAL_PIX_Y12P && bits == 12) {
        f.format = HAL_PIX_Y12P;
    }
    *want = f;
    d->fmt = f;
    d->cam_open = true;
    return 0;
}

static int cam_set_exposure(void *ctx, uint32_t exposure_us, float gain)
{
    sim_device *d = ctx;
    if (!d->cam_open) {
        return HAL_ESTATE;
    }
    if (exposure_us == 0 || exposure_us > 1000000u || !(gain > 0.0f) || gain > 64.0f) {
        return HAL_EINVAL;
    }
    d->exposure_us = exposure_us;
    d->gain = gain;
    return 0;
}

static int cam_start(void *ctx, int nbuffers)
{
    sim_device *d = ctx;
    if (!d->cam_open) {
        return HAL_ESTATE;
    }
    if (d->streaming) {
        return HAL_EBUSY;
    }
    if (nbuffers < 1 || nbuffers > SIM_MAX_BUFFERS) {
        return HAL_EINVAL;
    }
    d->frame_bytes = hal_row_bytes(d->fmt.format, d->fmt.width) * (size_t)d->fmt.height;
    for (int i = 0; i < nbuffers; i++) {
        d->buf[i] = malloc(d->frame_bytes);
        if (d->buf[i] == NULL) {
            free_buffers(d);
            return HAL_ENOMEM;
        }
        d->lent[i] = false;
    }
    d->nbuffers = nbuffers;
    d->streaming = true;
    d->last_start = -d->frame_period_us;
    return 0;
}

static int cam_dequeue(void *ctx, hal_frame *frame, int timeout_ms)
{
    sim_device *d = ctx;
    if (!d->streaming) {
        return HAL_ESTATE;
    }
    int slot = -1;
    for (int i = 0; i < d->nbuffers; i++) {
        if (!d->lent[i]) {
            slot = i;
            break;
        }
    }
    int64_t start = next_blank(d, d->now_us);
    if (start < d->last_start + d->frame_period_us) {
        start = d->last_start + d->frame_period_us;
    }
    int64_t ready = start + d->exposure_us;
    int64_t wait = ready - d->now_us;
    if (slot < 0 || (timeout_ms >= 0 && wait > (int64_t)timeout_ms * 1000)) {
        /* nothing will come in time (no free buffer: nothing at all) */
        if (timeout_ms > 0) {
            d->now_us += (int64_t)timeout_ms * 1000;
        }
        return timeout_ms == 0 ? HAL_EAGAIN : HAL_ETIMEDOUT;
    }
    /* render the image on the light path at the start of exposure */
    int img = image_at(d, start);
    sim_rigid m;
    double v[6];
    sim_motion_at(&d->motion, start * 1e-6, v);
    for (int a = 0; a < 3; a++) {
        v[a] += d->knobs.drift_mm_s[a] * start * 1e-6;
    }
    if (d->optics.tremor_mm > 0 || d->optics.tremor_deg > 0 || v[0] != 0 || v[1] != 0 || v[2] != 0) {
        sim_rigid_from6(v, &m);
    } else {
        sim_rigid_identity(&m);
    }
    if (d->hand_on) {
        if (d->hand_t0 < 0) {
            d->hand_t0 = d->npatterns > 0 && d->shown_at[0] >= 0 ? d->shown_at[0] : start;
            sim_hand_mean(&d->hand, 0.0, 1e-6 * (double)d->frame_period_us,
                          d->npatterns > 0 ? d->npatterns : 1, d->hand_mean);
        }
        sim_hand_apply(&d->hand, 1e-6 * (double)(start - d->hand_t0), d->hand_mean, &m);
    }
    if (sim_renderer_set_pose(d->rend, &m) != 0) {
        return HAL_ENOMEM;
    }
    double eg = (double)d->exposure_us / NOMINAL_EXPOSURE_US * d->gain * d->knobs.exposure_gain;
    const pde_pattern *pat = img >= 0 && img < d->npatterns ? &d->patterns[img] : NULL;
    uint64_t nseed = sim_rng_derive(d->seed, 1000u + d->sequence);
    if (sim_renderer_frame(d->rend, pat, eg, d->knobs.gamma, nseed, d->scratch) != 0) {
        return HAL_ENOMEM;
    }
    d->frames_rendered++;
    int W = d->fmt.width, H = d->fmt.height;
    int shift = d->sc->sensor.bit_depth - d->fmt.bit_depth;
    if (shift > 0) {
        size_t n = (size_t)W * H;
        for (size_t p = 0; p < n; p++) {
            d->scratch[p] = (uint16_t)(d->scratch[p] >> shift);
        }
    }
    sim_frame_pack(d->buf[slot], d->fmt.format, W, H, d->scratch);
    d->lent[slot] = true;
    memset(frame, 0, sizeof *frame);
    frame->data = d->buf[slot];
    frame->size = d->frame_bytes;
    frame->width = W;
    frame->height = H;
    frame->stride = (int)hal_row_bytes(d->fmt.format, W);
    frame->format = d->fmt.format;
    frame->bit_depth = d->fmt.bit_depth;
    frame->black_level = d->sc->sensor.black_level >> (shift > 0 ? shift : 0);
    frame->sequence = d->sequence++;
    frame->timestamp_us = start;
    frame->pattern_index = d->commanded >= 0 && d->commanded_at <= start ? d->commanded : HAL_PATTERN_UNKNOWN;
    frame->flags = 0;
    frame->buffer_index = slot;
    d->last_start = start;
    d->now_us = ready;
    return 0;
}

static int cam_requeue(void *ctx, const hal_frame *frame)
{
    sim_device *d = ctx;
    if (!d->streaming) {
        return HAL_ESTATE;
    }
    if (frame == NULL || frame->buffer_index < 0 || frame->buffer_index >= d->nbuffers ||
        !d->lent[frame->buffer_index]) {
        return HAL_EINVAL;
    }
    d->lent[frame->buffer_index] = false;
    return 0;
}

static int cam_stop(void *ctx)
{
    sim_device *d = ctx;
    if (!d->streaming) {
        return HAL_ESTATE;
    }
    free_buffers(d);
    d->streaming = false;
    return 0;
}

static void cam_close(void *ctx)
{
    sim_device *d = ctx;
    if (d->streaming) {
        cam_stop(d);
    }
    d->cam_open = false;
}

const hal_camera_ops sim_camera_ops = {cam_open, cam_set_exposure, cam_start, cam_dequeue,
                                       cam_requeue, cam_stop, cam_close, NULL, NULL};
