/*
 * hal/libcamera.h in a build without libcamera: every call says so.
 */
#include "hal/libcamera.h"

#ifndef HAVE_LIBCAMERA

#include <stdio.h>

static const char no_libcamera[] = "this build has no libcamera (pkg-config did not find it)";

bool hal_libcamera_available(void)
{
    return false;
}

int hal_libcamera_list(void (*fn)(void *ctx, const char *id, const char *model), void *ctx,
                       char *err, size_t errlen)
{
    (void)fn;
    (void)ctx;
    (void)err;
    (void)errlen;
    return 0; /* nothing to list */
}

int hal_libcamera_create(const char *id, hal_libcamera **out, char *err, size_t errlen)
{
    (void)id;
    *out = NULL;
    snprintf(err, errlen, "%s", no_libcamera);
    return HAL_ENODEV;
}

void hal_libcamera_destroy(hal_libcamera *c)
{
    (void)c;
}

const char *hal_libcamera_error(const hal_libcamera *c)
{
    (void)c;
    return no_libcamera;
}

static int none_open(void *ctx, hal_camera_format *want)
{
    (void)ctx;
    (void)want;
    return HAL_ENODEV;
}

static int none_exposure(void *ctx, uint32_t exposure_us, float gain)
{
    (void)ctx;
    (void)exposure_us;
    (void)gain;
    return HAL_ESTATE;
}

static int none_start(void *ctx, int n)
{
    (void)ctx;
    (void)n;
    return HAL_ESTATE;
}

static int none_dequeue(void *ctx, hal_frame *f, int timeout_ms)
{
    (void)ctx;
    (void)f;
    (void)timeout_ms;
    return HAL_ESTATE;
}

static int none_requeue(void *ctx, const hal_frame *f)
{
    (void)ctx;
    (void)f;
    return HAL_ESTATE;
}

static int none_stop(void *ctx)
{
    (void)ctx;
    return HAL_ESTATE;
}

static void none_close(void *ctx)
{
    (void)ctx;
}

const hal_camera_ops hal_libcamera_ops = {none_open, none_exposure, none_start, none_dequeue,
                                          none_requeue, none_stop, none_close, NULL, NULL};

#else
typedef int hal_libcamera_none_is_empty; /* the shim is built (hal/src/libcamera_dl.c loads it) */
#endif
