/*
 * Named HAL backends, chosen at run time ("--device sim:limb-ulcer", "--device
 * replay:CAPTURE", "--device v4l2:/dev/video0"). Each backend registers itself from
 * its own file; the program links the backends it wants (the host build links the
 * simulator's, the handheld's build the Linux ones), so the firmware can open any of
 * them without including their headers.
 */
#ifndef WOUNDSCAN_HAL_BACKEND_H
#define WOUNDSCAN_HAL_BACKEND_H

#include <stddef.h>

#include "hal/hal.h"
#include "pdecore/camera.h"

#ifdef __cplusplus
extern "C" {
#endif

/* What an opened device gives the session. The backend owns the contexts. */
typedef struct hal_device {
    hal_camera camera;
    hal_projector projector;
    hal_clock clock;
    /* the pattern set the device will project, when the backend fixes it (a recorded
     * capture does); count 0 when the session chooses */
    const pde_pattern *patterns;
    int npatterns;
    /* the calibration in force, when the backend knows it (NULL otherwise) */
    const pde_rig *rig;
    int black_level;
    /* what the device knows of the shot beyond frames, as a capture manifest: sensor,
     * calibration, annotations (aim point, outline), truth for a simulated scene; the
     * frame list names the patterns. NULL when the backend has none (a live camera
     * before the nurse traces). Owned by the backend. */
    const struct hal_capture *capture;
    void *backend_state;
} hal_device;

typedef struct hal_backend {
    const char *name;   /* the part before ':' in a device string */
    const char *usage;  /* one line: "sim:SCENE[,seed=S][,noise=L]" */
    /* Opens the device named by arg (the part after ':'). Returns 0, or a HAL_E* code
     * with a one-line reason in err. */
    int (*open)(const char *arg, hal_device *dev, char *err, size_t errlen);
    void (*close)(hal_device *dev);
} hal_backend;

/* Adds a backend to the registry (call from a constructor in the backend's file).
 * At most 16 backends. */
void hal_backend_register(const hal_backend *backend);

/* The backend with this name, or NULL. */
const hal_backend *hal_backend_find(const char *name);

/* The i-th registered backend, or NULL past the end (for --help listings). */
const hal_backend *hal_backend_at(int i);

/* Opens "NAME:ARG" through the registry. */
int hal_device_open(const char *spec, hal_device *dev, const hal_backend **backend,
                    char *err, size_t errlen);

#ifdef __cplusplus
}
#endif

#endif
