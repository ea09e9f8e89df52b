/*
 * Devices with calibration, projector, latency and capture saving (fw/hw.h), and the
 * latency measurement.
 */
#include "fw/hw.h"
#include "fw/status.h"
#include "hal/projector.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

void fw_hw_init(fw_hw *h)
{
    memset(h, 0, sizeof *h);
    h->latency_us = -1;
    h->cal_latency_us = NAN;
}

int fw_hw_arg(fw_hw *h, int argc, char **argv, int *i, char *err, size_t errlen)
{
    const char *a = argv[*i];
    const char **slot = strcmp(a, "--calibration") == 0    ? &h->calibration
                      : strcmp(a, "--projector") == 0      ? &h->projector
                      : strcmp(a, "--save-capture") == 0   ? &h->save_dir
                      : NULL;
    bool latency = strcmp(a, "--latency-us") == 0;
    if (slot == NULL && !latency) {
        return 0;
    }
    if (*i + 1 >= argc) {
        return fw_fail(err, errlen, FW_EUSAGE, "%s needs a value", a);
    }
    const char *v = argv[++*i];
    if (latency) {
        char *end;
        errno = 0;
        double d = strtod(v, &end);
        if (*v == '\0' || *end != '\0' || errno != 0 || !(d >= 0 && d < 1e7)) {
            return fw_fail(err, errlen, FW_EUSAGE, "--latency-us %s: expected microseconds, 0 to 10000000", v);
        }
        h->latency_us = d;
        return 1;
    }
    *slot = v;
    return 1;
}

static int hw_fail(fw_hw *h, int code, char *err, size_t errlen, const char *fmt, const char *a,
                   const char *b)
{
    snprintf(err, errlen, fmt, a, b);
    fw_hw_close(h);
    return code;
}

int fw_hw_open(fw_hw *h, const char *spec, char *err, size_t errlen)
{
    int rc = hal_device_open(spec, &h->dev, &h->backend, err, errlen);
    if (rc) {
        return rc;
    }
    h->open = true;
    hal_device *dev = &h->dev;
    if (h->calibration != NULL) {
        h->cal = malloc(sizeof *h->cal);
        if (h->cal == NULL) {
            return hw_fail(h, HAL_ENOMEM, err, errlen, "%s%s", "out of memory", "");
        }
        hal_capture file;
        char why[512];
        rc = hal_calibration_read(h->calibration, &file, &h->cal_latency_us, why, sizeof why);
        if (rc) {
            return hw_fail(h, rc, err, errlen, "%s%s", why, "");
        }
        if (dev->capture != NULL) {
            *h->cal = *dev->capture; /* keeps the device's annotations and truth */
        } else {
            hal_capture_init(h->cal);
        }
        h->cal->width = file.width;
        h->cal->height = file.height;
        h->cal->bit_depth = file.bit_depth;
        h->cal->black_level = file.black_level;
        h->cal->rig = file.rig;
        memcpy(h->cal->calibration_id, file.calibration_id, sizeof file.calibration_id);
        memcpy(h->cal->calibration_date, file.calibration_date, sizeof file.calibration_date);
        dev->capture = h->cal;
        dev->rig = &h->cal->rig;
        dev->black_level = file.black_level;
    }
    if (dev->capture == NULL) {
        return hw_fail(h, HAL_EINVAL, err, errlen,
                       "%s is a live camera without a calibration: give --calibration FILE (a JSON "
                       "object with a capture's \"sensor\" and \"calibration\" blocks and its id)%s",
                       spec, "");
    }
    if (h->projector != NULL) {
        int w = 0, ht = 0;
        char why[512];
        rc = hal_projector_open(h->projector, &h->own_projector, &w, &ht, why, sizeof why);
        if (rc) {
            return hw_fail(h, rc, err, errlen, "%s%s", why, "");
        }
        const pde_lens *pl = &dev->capture->rig.projector;
        if (w != pl->width || ht != pl->height) {
            char msg[256];
            snprintf(msg, sizeof msg, "%s is %dx%d, the calibration's projector %dx%d", h->projector, w,
                     ht, pl->width, pl->height);
            return hw_fail(h, HAL_EINVAL, err, errlen, "%s%s", msg, "");
        }
        dev->projector = h->own_projector;
    }
    if (dev->projector.ops == NULL) {
        return hw_fail(h, HAL_EINVAL, err, errlen,
                       "%s has no projector: give --projector fb:/dev/fbN or drm:/dev/dri/cardN%s", spec, "");
    }
    if (!h->no_sync) {
        double lat = h->latency_us >= 0 ? h->latency_us : !isnan(h->cal_latency_us) ? h->cal_latency_us : 0;
        hal_sync_init(&h->sync, dev->camera, dev->projector, (int64_t)llround(lat));
        dev->camera = hal_sync_camera(&h->sync);
        dev->projector = hal_sync_projector(&h->sync);
    }
    if (h->save_dir != NULL) {
        struct stat st;
        if (stat(h->save_dir, &st) != 0 && mkdir(h->save_dir, 0755) != 0) {
            return hw_fail(h, HAL_EIO, err, errlen, "--save-capture %s: %s", h->save_dir, strerror(errno));
        }
        if (stat(h->save_dir, &st) != 0 || !S_ISDIR(st.st_mode)) {
            return hw_fail(h, HAL_EIO, err, errlen, "--save-capture %s: %s", h->save_dir, "not a directory");
        }
        char probe[4200];
        snprintf(probe, sizeof probe, "%s/" HAL_CAPTURE_MANIFEST, h->save_dir);
        if (stat(probe, &st) == 0) {
            return hw_fail(h, HAL_EIO, err, errlen, "--save-capture %s: %s", h->save_dir,
                           "holds a capture already (nothing is overwritten)");
        }
        h->writer = malloc(sizeof *h->writer);
        if (h->writer == NULL) {
            return hw_fail(h, HAL_ENOMEM, err, errlen, "%s%s", "out of memory", "");
        }
        fw_capture_sink_init(h->writer, h->save_dir, dev->capture);
        h->writer_sink = fw_capture_sink_ops(h->writer);
    }
    return 0;
}

fw_scan_opts fw_hw_scan_opts(fw_hw *h)
{
    fw_scan_opts o = fw_scan_defaults();
    o.tee = h->writer != NULL ? &h->writer_sink : NULL;
    return o;
}

int fw_hw_finish(fw_hw *h, char *err, size_t errlen)
{
    return h->writer != NULL ? fw_capture_sink_finish(h->writer, err, errlen) : 0;
}

void fw_hw_close(fw_hw *h)
{
    if (h->open) {
        if (h->own_projector.ops != NULL) {
            h->own_projector.ops->close(h->own_projector.ctx);
            hal_projector_free(&h->own_projector);
        }
        h->backend->close(&h->dev);
        h->open = false;
    }
    if (h->writer != NULL) {
        fw_capture_sink_free(h->writer);
        free(h->writer);
        h->writer = NULL;
    }
    free(h->cal);
    h->cal = NULL;
}

/* ---- latency ------------------------------------------------------------------------------ */

static double frame_mean(const hal_frame *f)
{
    double sum = 0;
    long n = 0;
    for (int y = 0; y < f->height; y += 8) {
        for (int x = 0; x < f->width; x += 8) {
            sum += hal_frame_pixel(f, x, y);
            n++;
        }
    }
    return n ? sum / (double)n : 0;
}

static int cmp_i64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return x < y ? -1 : x > y;
}

#define SETTLE 4
#define WATCH 10

/* takes one frame: its mean and start of exposure */
static int watch(const hal_camera *cam, double *mean, int64_t *ts, char *err, size_t errlen)
{
    hal_frame f;
    int rc;
    for (int tries = 0; tries < 16; tries++) {
        rc = cam->ops->dequeue(cam->ctx, &f, 500);
        if (rc == HAL_EAGAIN || rc == HAL_EINTR) {
            continue;
        }
        if (rc) {
            fw_fail(err, errlen, rc, "the camera gave no frame");
            return rc;
        }
        *mean = frame_mean(&f);
        *ts = f.timestamp_us;
        cam->ops->requeue(cam->ctx, &f);
        return 0;
    }
    fw_fail(err, errlen, rc, "the camera gave no frame");
    return rc;
}

int fw_latency_measure(hal_device *dev, int flashes, fw_latency *out, char *err, size_t errlen)
{
    memset(out, 0, sizeof *out);
    if (flashes <= 0) {
        flashes = 3;
    }
    if (flashes > 16) {
        flashes = 16;
    }
    const hal_capture *meta = dev->capture;
    hal_camera *cam = &dev->camera;
    hal_projector *proj = &dev->projector;
    pde_pattern pats[2];
    memset(pats, 0, sizeof pats);
    pats[0].kind = PDE_PATTERN_BLACK;
    pats[1].kind = PDE_PATTERN_WHITE;
    int rc = proj->ops->load(proj->ctx, pats, 2);
    if (rc) {
        fw_fail(err, errlen, rc, "the projector refused the flash patterns");
        return rc;
    }
    hal_camera_format want = {meta->width, meta->height, meta->bit_depth <= 8 ? HAL_PIX_Y8 : HAL_PIX_Y16,
                              meta->bit_depth};
    rc = cam->ops->open(cam->ctx, &want);
    if (rc) {
        fw_fail(err, errlen, rc, "the camera did not open");
        return rc;
    }
    rc = cam->ops->start(cam->ctx, 4);
    if (rc) {
        fw_fail(err, errlen, rc, "the camera did not start");
        return rc;
    }
    int64_t lat[16], periods[16 * WATCH];
    int np = 0;
    double range = (double)((1 << want.bit_depth) - 1);
    for (int fl = 0; fl < flashes && rc == 0; fl++) {
        double dark = 0, m[WATCH];
        int64_t ts[WATCH], prev = 0;
        rc = proj->ops->show(proj->ctx, 0);
        for (int i = 0; i < SETTLE && rc == 0; i++) {
            rc = watch(cam, &dark, &ts[0], err, errlen);
        }
        if (rc == 0) {
            rc = proj->ops->show(proj->ctx, 1);
        }
        for (int i = 0; i < WATCH && rc == 0; i++) {
            rc = watch(cam, &m[i], &ts[i], err, errlen);
            if (rc == 0 && i > 0) {
                periods[np++] = ts[i] - prev;
            }
            prev = ts[i];
        }
        int64_t t_on = 0;
        if (rc == 0 && (rc = proj->ops->shown_at(proj->ctx, 1, &t_on)) != 0) {
            fw_fail(err, errlen, rc, "the projector did not report the flash");
        }
        if (rc) {
            break;
        }
        double bright = m[WATCH - 1];
        out->dark_dn = dark;
        out->bright_dn = bright;
        if (!(bright - dark >= 0.05 * range)) {
            snprintf(err, errlen, "the camera does not see the projector's flash (dark %.1f, lit %.1f DN): "
                     "point the scanner at a surface and check the projector", dark, bright);
            rc = HAL_EIO;
            break;
        }
        int first = -1;
        for (int i = 0; i < WATCH && first < 0; i++) {
            if (m[i] >= 0.5 * (dark + bright)) {
                first = i;
            }
        }
        lat[fl] = ts[first] - t_on;
        out->flashes++;
    }
    cam->ops->stop(cam->ctx);
    cam->ops->close(cam->ctx);
    proj->ops->blank(proj->ctx);
    if (rc) {
        return rc;
    }
    qsort(lat, (size_t)out->flashes, sizeof lat[0], cmp_i64);
    qsort(periods, (size_t)np, sizeof periods[0], cmp_i64);
    out->latency_us = lat[out->flashes / 2];
    out->min_us = lat[0];
    out->max_us = lat[out->flashes - 1];
    out->frame_period_us = np ? periods[np / 2] : 0;
    out->frames = out->frame_period_us > 0
                      ? (int)llround((double)out->latency_us / (double)out->frame_period_us)
                      : 0;
    if (out->latency_us < 0) {
        snprintf(err, errlen, "the camera saw the flash %lld us before the projector reported it: "
                 "the clocks disagree", (long long)-out->latency_us);
        return HAL_EIO;
    }
    return 0;
}
