/*
 * "libcamera:[ID]": a libcamera camera as a named backend (hal/backend.h); like
 * "v4l2:", it needs the firmware's --calibration and --projector.
 */
#include "hal/backend.h"
#include "hal/libcamera.h"

#include <stdio.h>

static int lc_backend_open(const char *arg, hal_device *dev, char *err, size_t errlen)
{
    hal_libcamera *c = NULL;
    int rc = hal_libcamera_create(arg, &c, err, errlen);
    if (rc) {
        return rc;
    }
    dev->camera.ops = &hal_libcamera_ops;
    dev->camera.ctx = c;
    dev->clock.ops = &hal_clock_monotonic_ops;
    dev->clock.ctx = NULL;
    dev->backend_state = c;
    return 0;
}

static void lc_backend_close(hal_device *dev)
{
    hal_libcamera_destroy(dev->backend_state);
    dev->backend_state = NULL;
}

static const hal_backend g_lc_backend = {
    "libcamera", "libcamera:[ID] --calibration FILE --projector SPEC (a libcamera camera; ID from woundscan devices)",
    lc_backend_open, lc_backend_close};

__attribute__((constructor)) static void lc_backend_register(void)
{
    hal_backend_register(&g_lc_backend);
}
