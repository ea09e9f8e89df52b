/*
 * The fbdev projector (hal/projector.h), from the Linux framebuffer API (linux/fb.h:
 * FBIOGET_VSCREENINFO, FBIOGET_FSCREENINFO, FBIOPAN_DISPLAY, FBIO_WAITFORVSYNC).
 */
#include "hal/projector.h"
#include "hal_priv.h"

#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/mman.h>

#include <linux/fb.h>

#include "pdecore/pattern.h"

#define MAX_CACHE_BYTES ((size_t)256 << 20)

#define ffail(p, code, ...) hal_fail((p)->err, sizeof (p)->err, (code), __VA_ARGS__)

#define SYS(call, ...) p->sys.ops->call(p->sys.ctx, __VA_ARGS__)

void hal_fbdev_init(hal_fbdev *p, const char *device)
{
    memset(p, 0, sizeof *p);
    snprintf(p->device, sizeof p->device, "%s", device != NULL ? device : "");
    p->gamma = 2.2;
    p->sys = hal_sys_kernel();
    p->clock.ops = &hal_clock_monotonic_ops;
    p->fd = -1;
}

static void fb_release(hal_fbdev *p)
{
    if (p->fb != NULL) {
        SYS(munmap, p->fb, p->fb_len);
    }
    p->fb = NULL;
    if (p->fd >= 0) {
        SYS(close, p->fd);
    }
    p->fd = -1;
    free(p->cache);
    p->cache = NULL;
    p->count = 0;
}

int hal_fbdev_open(hal_fbdev *p)
{
    if (p->fd >= 0) {
        return ffail(p, HAL_EBUSY, "%s: already open", p->device);
    }
    int fd = SYS(open, p->device, O_RDWR | O_CLOEXEC);
    if (fd < 0) {
        int e = errno;
        return ffail(p, e == ENOENT || e == ENODEV || e == ENXIO ? HAL_ENODEV : HAL_EIO,
                     "%s: cannot open: %s", p->device, strerror(e));
    }
    p->fd = fd;
    struct fb_var_screeninfo var;
    struct fb_fix_screeninfo fix;
    memset(&var, 0, sizeof var);
    memset(&fix, 0, sizeof fix);
    if (hal_sys_xioctl(p->sys, fd, FBIOGET_VSCREENINFO, &var) < 0 ||
        hal_sys_xioctl(p->sys, fd, FBIOGET_FSCREENINFO, &fix) < 0) {
        int e = errno;
        fb_release(p);
        return ffail(p, HAL_ENODEV, "%s: not a framebuffer (FBIOGET_VSCREENINFO: %s)", p->device,
                     strerror(e));
    }
    int bpp = (int)var.bits_per_pixel;
    p->grey = var.grayscale == 1 && bpp == 8;
    bool truecolor = fix.visual == FB_VISUAL_TRUECOLOR && (bpp == 16 || bpp == 24 || bpp == 32);
    const struct fb_bitfield *bf[3] = {&var.red, &var.green, &var.blue};
    for (int c = 0; c < 3 && truecolor; c++) {
        p->chan[c].offset = (int)bf[c]->offset;
        p->chan[c].length = (int)bf[c]->length;
        if (bf[c]->length < 1 || bf[c]->length > 8 || bf[c]->offset + bf[c]->length > (uint32_t)bpp) {
            truecolor = false;
        }
    }
    if (!(p->grey || truecolor) || var.xres < 1 || var.yres < 1 ||
        fix.line_length < var.xres * (uint32_t)(bpp / 8)) {
        fb_release(p);
        return ffail(p, HAL_EINVAL, "%s: %u bits per pixel, visual %u: not an 8-bit grey or 16/24/32-bit "
                     "true-colour framebuffer", p->device, var.bits_per_pixel, fix.visual);
    }
    p->width = (int)var.xres;
    p->height = (int)var.yres;
    p->bits_per_pixel = bpp;
    p->line_length = (int)fix.line_length;
    p->yres_virtual = (int)(var.yres_virtual > var.yres ? var.yres_virtual : var.yres);
    p->pan = p->yres_virtual >= 2 * p->height && fix.ypanstep <= 1;
    p->page = (int)(var.yoffset >= var.yres ? 1 : 0);
    p->fb_len = (size_t)fix.line_length * (size_t)p->yres_virtual;
    if (fix.smem_len != 0 && fix.smem_len < p->fb_len) {
        p->fb_len = fix.smem_len;
        p->pan = p->fb_len >= 2 * (size_t)fix.line_length * (size_t)p->height;
    }
    void *m = SYS(mmap, NULL, p->fb_len, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    if (m == MAP_FAILED) {
        int e = errno;
        fb_release(p);
        return ffail(p, HAL_ENOMEM, "%s: mmap: %s", p->device, strerror(e));
    }
    p->fb = m;
    uint32_t zero = 0;
    p->vsync = hal_sys_xioctl(p->sys, fd, FBIO_WAITFORVSYNC, &zero) == 0;
    for (int k = 0; k < HAL_PROJECTOR_MAX_PATTERNS; k++) {
        p->shown[k] = -1;
    }
    return 0;
}

/* one grey level v (0..255) as a pixel of the framebuffer's format */
static void put_pixel(const hal_fbdev *p, uint8_t *dst, unsigned v)
{
    if (p->grey) {
        dst[0] = (uint8_t)v;
        return;
    }
    uint32_t px = 0;
    for (int c = 0; c < 3; c++) {
        px |= (uint32_t)(v >> (8 - p->chan[c].length)) << p->chan[c].offset;
    }
    for (int b = 0; b < p->bits_per_pixel / 8; b++) {
        dst[b] = (uint8_t)(px >> (8 * b));
    }
}

static int fb_load(void *ctx, const pde_pattern *patterns, int count)
{
    hal_fbdev *p = ctx;
    if (p->fd < 0) {
        return HAL_ESTATE;
    }
    if (patterns == NULL || count < 1 || count > HAL_PROJECTOR_MAX_PATTERNS) {
        return ffail(p, HAL_EINVAL, "%s: %d patterns; 1 to %d", p->device, count,
                     HAL_PROJECTOR_MAX_PATTERNS);
    }
    size_t image = (size_t)p->line_length * (size_t)p->height;
    if (image * (size_t)count > MAX_CACHE_BYTES) {
        return ffail(p, HAL_ENOMEM, "%s: %d images of %zu bytes exceed 256 MiB", p->device, count, image);
    }
    uint8_t *cache = calloc((size_t)count, image);
    uint8_t *row = malloc((size_t)p->width);
    if (cache == NULL || row == NULL) {
        free(cache);
        free(row);
        return ffail(p, HAL_ENOMEM, "%s: no memory for %d images", p->device, count);
    }
    int bytes = p->bits_per_pixel / 8;
    for (int k = 0; k < count; k++) {
        for (int y = 0; y < p->height; y++) {
            if (pde_pattern_row_u8(&patterns[k], p->width, p->height, y, (pde_real)p->gamma, row) != 0) {
                free(cache);
                free(row);
                return ffail(p, HAL_EINVAL, "%s: pattern %d does not fit a %dx%d projector", p->device,
                             k, p->width, p->height);
            }
            uint8_t *dst = cache + (size_t)k * image + (size_t)y * (size_t)p->line_length;
            for (int x = 0; x < p->width; x++) {
                put_pixel(p, dst + (size_t)x * (size_t)bytes, row[x]);
            }
        }
    }
    free(row);
    free(p->cache);
    p->cache = cache;
    p->image_bytes = image;
    p->count = count;
    for (int k = 0; k < HAL_PROJECTOR_MAX_PATTERNS; k++) {
        p->shown[k] = -1;
    }
    return 0;
}

static void wait_vsync(hal_fbdev *p)
{
    if (p->vsync) {
        uint32_t zero = 0;
        (void)hal_sys_xioctl(p->sys, p->fd, FBIO_WAITFORVSYNC, &zero);
    }
}

/* puts an image (NULL: black) on the output; returns 0 or HAL_EIO */
static int present(hal_fbdev *p, const uint8_t *image)
{
    if (p->pan) {
        int back = 1 - p->page;
        uint8_t *dst = p->fb + (size_t)back * (size_t)p->height * (size_t)p->line_length;
        if (image != NULL) {
            memcpy(dst, image, p->image_bytes);
        } else {
            memset(dst, 0, p->image_bytes);
        }
        struct fb_var_screeninfo var;
        memset(&var, 0, sizeof var);
        if (hal_sys_xioctl(p->sys, p->fd, FBIOGET_VSCREENINFO, &var) < 0) {
            return ffail(p, HAL_EIO, "%s: FBIOGET_VSCREENINFO: %s", p->device, strerror(errno));
        }
        var.yoffset = (uint32_t)(back * p->height);
        var.xoffset = 0;
        if (hal_sys_xioctl(p->sys, p->fd, FBIOPAN_DISPLAY, &var) < 0) {
            return ffail(p, HAL_EIO, "%s: FBIOPAN_DISPLAY: %s", p->device, strerror(errno));
        }
        p->page = back;
        wait_vsync(p);
        return 0;
    }
    wait_vsync(p);
    if (image != NULL) {
        memcpy(p->fb, image, p->image_bytes);
    } else {
        memset(p->fb, 0, p->image_bytes);
    }
    return 0;
}

static int fb_show(void *ctx, int k)
{
    hal_fbdev *p = ctx;
    if (p->fd < 0 || p->count == 0) {
        return HAL_ESTATE;
    }
    if (k < 0 || k >= p->count) {
        return HAL_EINVAL;
    }
    int rc = present(p, p->cache + (size_t)k * p->image_bytes);
    if (rc == 0) {
        p->shown[k] = p->clock.ops->now_us(p->clock.ctx);
    }
    return rc;
}

static int fb_blank(void *ctx)
{
    hal_fbdev *p = ctx;
    if (p->fd < 0) {
        return HAL_ESTATE;
    }
    return present(p, NULL);
}

int hal_shown_at(const int64_t *shown, int count, int k, int64_t *t_us)
{
    if (k < 0 || k >= count || t_us == NULL) {
        return HAL_EINVAL;
    }
    if (shown[k] < 0) {
        return HAL_ESTATE;
    }
    *t_us = shown[k];
    return 0;
}

static int fb_shown_at(void *ctx, int k, int64_t *t_us)
{
    hal_fbdev *p = ctx;
    return hal_shown_at(p->shown, p->count, k, t_us);
}

static void fb_close(void *ctx)
{
    hal_fbdev *p = ctx;
    if (p->fd >= 0 && p->fb != NULL) {
        (void)present(p, NULL);
    }
    fb_release(p);
}

const hal_projector_ops hal_fbdev_ops = {fb_load, fb_show, fb_blank, fb_shown_at, fb_close};
