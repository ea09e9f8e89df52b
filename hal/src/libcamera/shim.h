/*
 * The libcamera shim's entry (private to hal): the shim (shim.cpp) is built as its own
 * shared object, linked against libcamera, and loaded by hal/src/libcamera_dl.c on the
 * first call of hal/libcamera.h, so that a process that never opens a libcamera camera
 * does not load libcamera and its libraries (about 20 ms of CPU a process start,
 * docs/results.md "Speed").
 */
#ifndef WOUNDSCAN_HAL_LIBCAMERA_SHIM_H
#define WOUNDSCAN_HAL_LIBCAMERA_SHIM_H

#include "hal/libcamera.h"

#ifdef __cplusplus
extern "C" {
#endif

/* hal/libcamera.h's calls, as the shim implements them */
typedef struct hal_lcshim {
    const hal_camera_ops *ops;
    int (*list)(void (*fn)(void *ctx, const char *id, const char *model), void *ctx, char *err,
                size_t errlen);
    int (*create)(const char *id, hal_libcamera **out, char *err, size_t errlen);
    void (*destroy)(hal_libcamera *c);
    const char *(*error)(const hal_libcamera *c);
} hal_lcshim;

/* the shared object's file name and its one exported function, which returns the table */
#define HAL_LCSHIM_FILE "libwoundscan-libcamera.so"
#define HAL_LCSHIM_ENTRY "hal_lcshim_get"
typedef const hal_lcshim *(*hal_lcshim_get_fn)(void);

#ifdef __cplusplus
}
#endif

#endif
