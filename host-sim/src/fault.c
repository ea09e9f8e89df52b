/*
 * The fault-injecting camera wrapper (see sim/fault.h).
 */
#include "sim/fault.h"
#include "sim/simhal.h"
#include "sim/util.h"

#include "hal/capture.h"
#include "hal/text.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define OWN_TAG 0x40000000

static const sim_fault_knob g_off = {0.0, -1, 0};

void sim_fault_config_none(sim_fault_config *c)
{
    memset(c, 0, sizeof *c);
    c->drop = c->duplicate = c->corrupt = c->late = c->eio = c->buf_error = g_off;
    c->eagain = c->eintr = c->timeout = g_off;
    c->late_us = 8000;
}

void sim_fault_init(sim_fault *f, hal_camera inner, const sim_fault_config *cfg)
{
    memset(f, 0, sizeof *f);
    f->inner = inner;
    f->cfg = *cfg;
    if (f->cfg.late_us <= 0) {
        f->cfg.late_us = 8000;
    }
    sim_rng_seed(&f->rng, cfg->seed);
    f->dup_slot = -1;
}

void sim_fault_free(sim_fault *f)
{
    for (int i = 0; i < SIM_FAULT_SLOTS; i++) {
        free(f->slot[i]);
        f->slot[i] = NULL;
    }
    free(f->scratch);
    f->scratch = f->scratch2 = NULL;
}

hal_camera sim_fault_camera(sim_fault *f)
{
    hal_camera c = {&sim_fault_ops, f};
    return c;
}

/* the probability is drawn whenever it is set, so a knob's stream does not depend on
 * the others' schedules */
static bool fires(sim_fault *f, const sim_fault_knob *k, unsigned long idx)
{
    bool hit = false;
    if (k->at >= 0 && idx == (unsigned long)k->at) {
        hit = true;
    }
    if (k->every > 0 && (idx + 1) % (unsigned long)k->every == 0) {
        hit = true;
    }
    if (k->prob > 0 && sim_rng_uniform(&f->rng) < k->prob) {
        hit = true;
    }
    return hit;
}

static int take_slot(sim_fault *f, size_t bytes)
{
    if (bytes != f->slot_bytes) {
        for (int i = 0; i < SIM_FAULT_SLOTS; i++) {
            if (f->slot_lent[i]) {
                return -1; /* the frame size changed under lent frames */
            }
            free(f->slot[i]);
            f->slot[i] = NULL;
        }
        f->slot_bytes = bytes;
    }
    for (int i = 0; i < SIM_FAULT_SLOTS; i++) {
        if (!f->slot_lent[i] && i != f->dup_slot) {
            if (f->slot[i] == NULL) {
                f->slot[i] = malloc(bytes);
                if (f->slot[i] == NULL) {
                    return -1;
                }
            }
            return i;
        }
    }
    return -1;
}

static int ensure_scratch(sim_fault *f, size_t n)
{
    if (f->scratch_n >= n) {
        return 0;
    }
    free(f->scratch);
    f->scratch = malloc(sizeof(uint16_t) * 2 * n);
    if (f->scratch == NULL) {
        f->scratch_n = 0;
        return -1;
    }
    f->scratch2 = f->scratch + n;
    f->scratch_n = n;
    return 0;
}

static void unpack(const hal_frame *fr, const uint8_t *data, uint16_t *px)
{
    hal_frame t = *fr;
    t.data = data;
    for (int y = 0; y < fr->height; y++) {
        for (int x = 0; x < fr->width; x++) {
            px[(size_t)y * fr->width + x] = hal_frame_pixel(&t, x, y);
        }
    }
}

static void pack(const hal_frame *fr, uint8_t *data, const uint16_t *px)
{
    for (int y = 0; y < fr->height; y++) {
        hal_pack_row(fr->format, px + (size_t)y * fr->width, fr->width, data + (size_t)y * fr->stride);
    }
}

/* a band of 8-64 rows replaced by random samples */
static void damage_band(sim_fault *f, const hal_frame *fr, uint8_t *data)
{
    int h = 8 + (int)(sim_rng_uniform(&f->rng) * 57.0);
    if (h > fr->height) {
        h = fr->height;
    }
    int y0 = (int)(sim_rng_uniform(&f->rng) * (fr->height - h + 1));
    uint32_t maxv = (1u << fr->bit_depth) - 1u;
    uint16_t *row = malloc(sizeof(uint16_t) * (size_t)fr->width);
    if (row == NULL) {
        return;
    }
    for (int y = y0; y < y0 + h; y++) {
        for (int x = 0; x < fr->width; x++) {
            row[x] = (uint16_t)(sim_rng_u64(&f->rng) % (maxv + 1u));
        }
        hal_pack_row(fr->format, row, fr->width, data + (size_t)y * fr->stride);
    }
    free(row);
}

static int fault_open(void *ctx, hal_camera_format *want)
{
    sim_fault *f = ctx;
    return f->inner.ops->open(f->inner.ctx, want);
}

static int fault_set_exposure(void *ctx, uint32_t us, float gain)
{
    sim_fault *f = ctx;
    return f->inner.ops->set_exposure(f->inner.ctx, us, gain);
}

static int fault_start(void *ctx, int n)
{
    sim_fault *f = ctx;
    f->dup_pending = false;
    f->gap_pending = false;
    return f->inner.ops->start(f->inner.ctx, n);
}

static int fault_dequeue(void *ctx, hal_frame *frame, int timeout_ms)
{
    sim_fault *f = ctx;
    sim_fault_config *c = &f->cfg;
    unsigned long call = f->counts.calls++;
    if (fires(f, &c->eagain, call)) {
        f->counts.eagain++;
        return HAL_EAGAIN;
    }
    if (fires(f, &c->eintr, call)) {
        f->counts.eintr++;
        return HAL_EINTR;
    }
    if (fires(f, &c->timeout, call)) {
        f->counts.timeouts++;
        return HAL_ETIMEDOUT;
    }
    if (f->dup_pending) {
        int s = take_slot(f, f->slot_bytes);
        if (s < 0) {
            return HAL_ENOMEM;
        }
        memcpy(f->slot[s], f->slot[f->dup_slot], f->slot_bytes);
        *frame = f->dup_frame;
        frame->data = f->slot[s];
        frame->buffer_index = OWN_TAG | s;
        f->slot_lent[s] = true;
        f->dup_pending = false;
        f->dup_slot = -1;
        f->counts.duplicated++;
        f->counts.delivered++;
        return 0;
    }
    int rc;
    for (int guard = 0;; guard++) {
        rc = f->inner.ops->dequeue(f->inner.ctx, frame, timeout_ms);
        if (rc) {
            return rc;
        }
        unsigned long idx = f->counts.inner_frames++;
        if (fires(f, &c->eio, idx)) {
            f->inner.ops->requeue(f->inner.ctx, frame);
            f->counts.eio++;
            return HAL_EIO;
        }
        if (fires(f, &c->drop, idx) && guard < 64) {
            f->inner.ops->requeue(f->inner.ctx, frame);
            f->counts.dropped++;
            f->gap_pending = true;
            continue;
        }
        break;
    }
    unsigned long idx = f->counts.inner_frames - 1;
    bool corrupt = fires(f, &c->corrupt, idx);
    bool buferr = fires(f, &c->buf_error, idx);
    bool dup = fires(f, &c->duplicate, idx);
    bool late = fires(f, &c->late, idx);
    bool gam = c->gamma > 0 && c->gamma != 1.0;
    bool gain = c->gain > 0 && c->gain != 1.0;
    double sx = c->shift_px[0] * (double)f->frame_no, sy = c->shift_px[1] * (double)f->frame_no;
    bool shift = sx != 0 || sy != 0;
    f->frame_no++;
    if (corrupt || buferr || dup || gam || gain || shift) {
        size_t bytes = (size_t)frame->stride * (size_t)frame->height;
        int s = take_slot(f, bytes);
        if (s < 0) {
            f->inner.ops->requeue(f->inner.ctx, frame);
            return HAL_ENOMEM;
        }
        uint8_t *dst = f->slot[s];
        if (gam || gain || shift) {
            size_t n = (size_t)frame->width * frame->height;
            if (ensure_scratch(f, n) != 0) {
                f->inner.ops->requeue(f->inner.ctx, frame);
                return HAL_ENOMEM;
            }
            unpack(frame, frame->data, f->scratch);
            const double black = frame->black_level, maxv = (double)((1u << frame->bit_depth) - 1u);
            const double range = maxv - black;
            if (shift) {
                /* out(x, y) = in(x - sx, y - sy), bilinear, edges clamped */
                for (int y = 0; y < frame->height; y++) {
                    for (int x = 0; x < frame->width; x++) {
                        double xs = x - sx, ys = y - sy;
                        xs = xs < 0 ? 0 : (xs > frame->width - 1 ? frame->width - 1 : xs);
                        ys = ys < 0 ? 0 : (ys > frame->height - 1 ? frame->height - 1 : ys);
                        int x0 = (int)xs, y0 = (int)ys;
                        int x1 = x0 + 1 < frame->width ? x0 + 1 : x0, y1 = y0 + 1 < frame->height ? y0 + 1 : y0;
                        double ax = xs - x0, ay = ys - y0;
                        const uint16_t *p = f->scratch;
                        int W = frame->width;
                        double v = (1 - ay) * ((1 - ax) * p[(size_t)y0 * W + x0] + ax * p[(size_t)y0 * W + x1]) +
                                   ay * ((1 - ax) * p[(size_t)y1 * W + x0] + ax * p[(size_t)y1 * W + x1]);
                        f->scratch2[(size_t)y * W + x] = (uint16_t)(v + 0.5);
                    }
                }
                memcpy(f->scratch, f->scratch2, sizeof(uint16_t) * n);
                f->counts.shifted++;
            }
            if (gam || gain) {
                for (size_t p = 0; p < n; p++) {
                    double v = f->scratch[p] - black;
                    if (v > 0 && range > 0) {
                        if (gam) {
                            v = range * pow(v / range, c->gamma);
                        }
                        if (gain) {
                            v *= c->gain;
                        }
                    }
                    double o = black + v;
                    o = o < 0 ? 0 : (o > maxv ? maxv : o);
                    f->scratch[p] = (uint16_t)(o + 0.5 > maxv ? maxv : o + 0.5);
                }
                if (gam) {
                    f->counts.gamma++;
                }
                if (gain) {
                    f->counts.saturated++;
                }
            }
            memset(dst, 0, bytes);
            pack(frame, dst, f->scratch);
        } else {
            memcpy(dst, frame->data, bytes);
        }
        f->inner.ops->requeue(f->inner.ctx, frame);
        if (corrupt || buferr) {
            damage_band(f, frame, dst);
        }
        frame->data = dst;
        frame->size = bytes;
        frame->buffer_index = OWN_TAG | s;
        f->slot_lent[s] = true;
    }
    if (corrupt) {
        f->counts.corrupted++;
    }
    if (buferr) {
        frame->flags |= HAL_FRAME_ERR_CORRUPT;
        f->counts.buf_error++;
    }
    if (late) {
        frame->timestamp_us += c->late_us;
        frame->flags |= HAL_FRAME_ERR_LATE;
        f->counts.late++;
    }
    if (c->sync_offset != 0 && frame->pattern_index != HAL_PATTERN_UNKNOWN) {
        frame->pattern_index += c->sync_offset;
        f->counts.sync_shifted++;
    }
    if (f->gap_pending) {
        frame->flags |= HAL_FRAME_ERR_DROPPED;
        f->gap_pending = false;
    }
    if (dup) {
        /* keep a copy for the next dequeue */
        int s = take_slot(f, (size_t)frame->stride * (size_t)frame->height);
        if (s >= 0) {
            memcpy(f->slot[s], frame->data, f->slot_bytes);
            f->dup_slot = s;
            f->dup_frame = *frame;
            f->dup_pending = true;
        }
    }
    f->counts.delivered++;
    return 0;
}

static int fault_requeue(void *ctx, const hal_frame *frame)
{
    sim_fault *f = ctx;
    if (frame != NULL && (frame->buffer_index & OWN_TAG)) {
        int s = frame->buffer_index & ~OWN_TAG;
        if (s < 0 || s >= SIM_FAULT_SLOTS || !f->slot_lent[s]) {
            return HAL_EINVAL;
        }
        f->slot_lent[s] = false;
        return 0;
    }
    return f->inner.ops->requeue(f->inner.ctx, frame);
}

static int fault_stop(void *ctx)
{
    sim_fault *f = ctx;
    for (int i = 0; i < SIM_FAULT_SLOTS; i++) {
        f->slot_lent[i] = false;
    }
    f->dup_pending = false;
    f->dup_slot = -1;
    return f->inner.ops->stop(f->inner.ctx);
}

static void fault_close(void *ctx)
{
    sim_fault *f = ctx;
    f->inner.ops->close(f->inner.ctx);
}

static const char *fault_why(void *ctx)
{
    sim_fault *f = ctx;
    return f->inner.ops->why != NULL ? f->inner.ops->why(f->inner.ctx) : NULL;
}

const hal_camera_ops sim_fault_ops = {fault_open, fault_set_exposure, fault_start, fault_dequeue,
                                      fault_requeue, fault_stop, fault_close, fault_why, NULL};

/* ---- parsing ---------------------------------------------------------------------------------- */

/* the decimal digits at s as an integer 0..hi (strict: no sign, no space); the digits'
 * length, 0 when none or beyond hi */
static size_t scan_count(const char *s, long hi, long *out)
{
    size_t n = 0;
    long v = 0;
    while (s[n] >= '0' && s[n] <= '9') {
        v = v * 10 + (s[n] - '0');
        if (v > hi) {
            return 0;
        }
        n++;
    }
    *out = v;
    return n;
}

static int parse_knob(sim_fault_knob *k, const char *key, const char *v, char *err, size_t errlen)
{
    *k = g_off;
    const char *p = v;
    if (*p == '\0') {
        return sim_fail(err, errlen, "fault %s: expected P, @INDEX or %%EVERY", key);
    }
    while (*p) {
        size_t used;
        if (*p == '@' || *p == '%') {
            long n = 0;
            used = scan_count(p + 1, 1000000, &n);
            if (used == 0 || (*p == '%' && n == 0)) {
                return sim_fail(err, errlen, "fault %s: '%s': expected P, @INDEX or %%EVERY", key, v);
            }
            if (*p == '@') {
                k->at = (int)n;
            } else {
                k->every = (int)n;
            }
            used++;
        } else {
            double d = 0;
            used = hal_scan_number(p, &d);
            if (used == 0 || !(d >= 0 && d <= 1)) {
                return sim_fail(err, errlen, "fault %s: '%s': a probability must be in [0, 1]", key, v);
            }
            k->prob = d;
        }
        p += used;
        if (*p == '+' && p[1] != '\0') {
            p++;
        } else if (*p != '\0') {
            return sim_fail(err, errlen, "fault %s: '%s': expected P, @INDEX or %%EVERY joined by +", key, v);
        }
    }
    return 0;
}

int sim_fault_parse(sim_fault_config *c, const char *spec, char *err, size_t errlen)
{
    char buf[1024];
    if (strlen(spec) >= sizeof buf) {
        return sim_fail(err, errlen, "fault list too long");
    }
    strcpy(buf, spec);
    char *save = NULL;
    for (char *tok = strtok_r(buf, ",", &save); tok != NULL; tok = strtok_r(NULL, ",", &save)) {
        char *eq = strchr(tok, '=');
        if (eq == NULL) {
            return sim_fail(err, errlen, "fault '%s': expected KEY=VALUE", tok);
        }
        *eq = '\0';
        const char *key = tok, *v = eq + 1;
        struct { const char *name; sim_fault_knob *k; } knobs[] = {
            {"drop", &c->drop}, {"dup", &c->duplicate}, {"corrupt", &c->corrupt}, {"late", &c->late},
            {"eio", &c->eio}, {"buferr", &c->buf_error}, {"eagain", &c->eagain}, {"eintr", &c->eintr},
            {"timeout", &c->timeout}};
        bool done = false;
        for (size_t i = 0; i < sizeof knobs / sizeof knobs[0]; i++) {
            if (strcmp(key, knobs[i].name) == 0) {
                if (parse_knob(knobs[i].k, key, v, err, errlen) != 0) {
                    return -1;
                }
                done = true;
            }
        }
        if (done) {
            continue;
        }
        long long n = 0;
        double d = 0;
        if (strcmp(key, "sync") == 0) {
            if (!hal_parse_int(v, -8, 8, &n)) {
                return sim_fail(err, errlen, "fault sync: '%s': an integer -8..8", v);
            }
            c->sync_offset = (int)n;
        } else if (strcmp(key, "gamma") == 0 || strcmp(key, "gain") == 0) {
            if (!hal_parse_number(v, 0, 100, &d) || !(d > 0)) {
                return sim_fail(err, errlen, "fault %s: '%s': a number in (0, 100]", key, v);
            }
            *(strcmp(key, "gamma") == 0 ? &c->gamma : &c->gain) = d;
        } else if (strcmp(key, "shift") == 0) {
            double a = 0, b = 0;
            size_t used = hal_scan_number(v, &a);
            if (used == 0 || v[used] != '/' || !hal_parse_number(v + used + 1, -100, 100, &b) ||
                fabs(a) > 100) {
                return sim_fail(err, errlen, "fault shift: '%s': expected DX/DY (pixels per frame)", v);
            }
            c->shift_px[0] = a;
            c->shift_px[1] = b;
        } else if (strcmp(key, "late_us") == 0) {
            if (!hal_parse_int(v, 1, 10000000, &n)) {
                return sim_fail(err, errlen, "fault late_us: '%s': an integer 1..1e7", v);
            }
            c->late_us = (int64_t)n;
        } else if (strcmp(key, "fseed") == 0) {
            uint64_t u = 0;
            if (!hal_parse_u64(v, UINT64_MAX, &u)) {
                return sim_fail(err, errlen, "fault fseed: '%s': an integer", v);
            }
            c->seed = u;
        } else {
            return sim_fail(err, errlen, "fault '%s': unknown (drop dup corrupt late eio buferr eagain eintr timeout sync gamma gain shift late_us fseed)", key);
        }
    }
    return 0;
}
