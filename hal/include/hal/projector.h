/*
 * Linux projector backends: the pattern set shown full-screen on a framebuffer device
 * (fbdev, /dev/fbN) or a DRM/KMS output (/dev/dri/cardN) through dumb buffers, with the
 * time each pattern went out (a vsync or page-flip event) as shown_at.
 *
 * Pixels: pattern k's projector pixel (x, y) is pde_pattern_row_u8's value for row y at
 * column x, gamma-encoded with the backend's gamma (patterns are defined in linear
 * light), written to every colour channel (a grey image). The output must be the
 * calibration's projector size: load() refuses patterns for a wider projector, and the
 * caller checks width and height against the calibration.
 *
 * System calls go through p->sys (hal/sys.h): the kernel unless a test puts an
 * emulated device there between init and open. Times are on p->clock (the HAL clock,
 * CLOCK_MONOTONIC by default); DRM events carry the kernel's CLOCK_MONOTONIC time.
 *
 * fbdev   open: FBIOGET_VSCREENINFO / FBIOGET_FSCREENINFO, mmap of the whole
 *         framebuffer; 8-bit grey, 16 (RGB565 and the like), 24 and 32 bits per pixel by
 *         the var info's bit fields. load renders every pattern into memory in the
 *         framebuffer's format (HAL_ENOMEM past 256 MiB). With a virtual height of at
 *         least twice the visible one it is double buffered: show copies the image to
 *         the hidden page and pans to it (FBIOPAN_DISPLAY), then waits for the vertical
 *         blank (FBIO_WAITFORVSYNC, when the driver has it); otherwise it waits for the
 *         blank and copies into the visible page. shown_at is the clock after the wait.
 * DRM     open: the node, then mode setting through libdrm (the first connected
 *         connector, its preferred mode, a CRTC its encoder can drive) unless crtc_id
 *         and width/height were set before open. load creates one dumb buffer per
 *         pattern and one black one (DRM_IOCTL_MODE_CREATE_DUMB, ADDFB, MAP_DUMB, mmap)
 *         and renders each, in XRGB8888, before the sequence. show(k) queues a page flip
 *         to pattern k's buffer (DRM_IOCTL_MODE_PAGE_FLIP with an event; a flip still
 *         pending is waited for first, up to 100 ms); shown_at reads the flip-complete
 *         events that arrived (read(), without blocking) and gives the event's time,
 *         HAL_ESTATE while k's flip is pending.
 * Errors: HAL_ENODEV (no such node, not that kind of device, no connected output),
 * HAL_EINVAL (an unsupported pixel layout, patterns for another size), HAL_ENOMEM,
 * HAL_EIO (an ioctl failed), HAL_ETIMEDOUT (no flip event), with the reason in p->err.
 */
#ifndef WOUNDSCAN_HAL_PROJECTOR_H
#define WOUNDSCAN_HAL_PROJECTOR_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hal/hal.h"
#include "hal/sys.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HAL_PROJECTOR_MAX_PATTERNS 64

typedef struct hal_fbdev {
    /* configuration (hal_fbdev_init's defaults; change before open) */
    char device[256];
    double gamma;            /* the projector's gamma (2.2) */
    hal_sys sys;
    hal_clock clock;
    /* after open */
    int width, height;       /* visible pixels */
    int bits_per_pixel, line_length;
    /* private */
    int fd;
    uint8_t *fb;
    size_t fb_len;
    int yres_virtual, page;
    bool pan, vsync;
    struct { int offset, length; } chan[3];   /* red, green, blue */
    bool grey;
    uint8_t *cache;          /* count images of height * line_length bytes */
    size_t image_bytes;
    int count;
    int64_t shown[HAL_PROJECTOR_MAX_PATTERNS];
    char err[256];
} hal_fbdev;

void hal_fbdev_init(hal_fbdev *p, const char *device);
int hal_fbdev_open(hal_fbdev *p);
extern const hal_projector_ops hal_fbdev_ops;   /* ctx = the hal_fbdev; close unmaps */

typedef struct hal_drm_buffer {
    uint32_t handle, fb_id, pitch;
    uint64_t size;
    uint8_t *map;
} hal_drm_buffer;

typedef struct hal_drm {
    /* configuration */
    char device[256];
    double gamma;
    hal_sys sys;
    hal_clock clock;
    uint32_t crtc_id;        /* 0: found by mode setting at open */
    int width, height;       /* the mode's; set with crtc_id to skip mode setting */
    /* private */
    int fd;
    uint32_t connector_id;
    void *mode;              /* the libdrm mode to set (malloc'ed), NULL when given */
    hal_drm_buffer buf[HAL_PROJECTOR_MAX_PATTERNS + 1];   /* the last: black */
    int count, nbuf;
    bool flip_pending, crtc_set;
    int pending, front;      /* buffer index of the pending flip / on screen, -1 none */
    unsigned long flips, events;
    int64_t shown[HAL_PROJECTOR_MAX_PATTERNS + 1];
    char err[256];
} hal_drm;

void hal_drm_init(hal_drm *p, const char *device);
int hal_drm_open(hal_drm *p);
extern const hal_projector_ops hal_drm_ops;

/* Opens "fb:/dev/fbN" or "drm:/dev/dri/cardN" as a projector into *proj, with its state
 * malloc'ed (hal_projector_free releases it after proj->ops->close). Returns 0 or a
 * HAL_E* code with the reason in err. */
int hal_projector_open(const char *spec, hal_projector *proj, int *width, int *height,
                       char *err, size_t errlen);
void hal_projector_free(hal_projector *proj);

#ifdef __cplusplus
}
#endif

#endif
