/*
 * "v4l2:/dev/videoN": a live V4L2 camera as a named backend (hal/backend.h). It knows
 * neither the calibration nor the projector: the firmware adds both (woundscan's
 * --calibration and --projector) and refuses a live device without them.
 */
#include "hal/backend.h"
#include "hal/v4l2.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int v4l2_backend_open(const char *arg, hal_device *dev, char *err, size_t errlen)
{
    if (arg[0] != '/') {
        snprintf(err, errlen, "v4l2: expected v4l2:/dev/videoN, not '%s'", arg);
        return HAL_EINVAL;
    }
    hal_v4l2 *v = malloc(sizeof *v);
    if (v == NULL) {
        return HAL_ENOMEM;
    }
    hal_v4l2_init(v, arg);
    dev->camera.ops = &hal_v4l2_ops;
    dev->camera.ctx = v;
    dev->clock.ops = &hal_clock_monotonic_ops;
    dev->clock.ctx = NULL;
    dev->backend_state = v;
    return 0;
}

static void v4l2_backend_close(hal_device *dev)
{
    hal_v4l2 *v = dev->backend_state;
    if (v != NULL) {
        hal_v4l2_ops.close(v);
        free(v);
    }
    dev->backend_state = NULL;
}

static const hal_backend g_v4l2_backend = {
    "v4l2", "v4l2:/dev/videoN --calibration FILE --projector fb:/dev/fbN|drm:/dev/dri/cardN",
    v4l2_backend_open, v4l2_backend_close};

__attribute__((constructor)) static void v4l2_backend_register(void)
{
    hal_backend_register(&g_v4l2_backend);
}
