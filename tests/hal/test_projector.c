/* The Linux projector backends without hardware, through the system-call seam
 * (hal/sys.h):
 *   fbdev against an emulated framebuffer: a memfd mapped for real, with the fbdev
 *     ioctls (VSCREENINFO, FSCREENINFO, PAN_DISPLAY, WAITFORVSYNC) answered here; every
 *     pattern of the standard set is checked pixel by pixel against
 *     pde_pattern_row_u8, in 32- and 16-bit layouts, double and single buffered.
 *   DRM against emulated DRM ioctls (dumb buffers, ADDFB, MAP_DUMB, PAGE_FLIP with
 *     events read from the descriptor): pattern upload (pixels again), the flip
 *     bookkeeping (one flip pending at most, shown_at from the event's time) and the
 *     release of every buffer. Mode setting needs hardware and is not run here. */
#define _GNU_SOURCE /* memfd_create */
#include "testkit.h"
#include "hal/projector.h"
#include "pdecore/pattern.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <linux/fb.h>
#ifdef HAVE_LIBDRM
#include <drm.h>
#include <drm_mode.h>
#endif

#define PW 160
#define PH 90

/* ---- emulated framebuffer ---------------------------------------------------------------- */

static struct fbemu {
    int fd;                 /* a memfd */
    uint8_t *mem;           /* our own mapping of it */
    size_t len;
    struct fb_var_screeninfo var;
    struct fb_fix_screeninfo fix;
    int vsyncs, pans;
    bool no_vsync;
} fe;

static void fbemu_setup(int bpp, bool rgb565, int virt_pages)
{
    memset(&fe, 0, sizeof fe);
    fe.var.xres = fe.var.xres_virtual = PW;
    fe.var.yres = PH;
    fe.var.yres_virtual = PH * (uint32_t)virt_pages;
    fe.var.bits_per_pixel = (uint32_t)bpp;
    if (rgb565) {
        fe.var.red = (struct fb_bitfield){11, 5, 0};
        fe.var.green = (struct fb_bitfield){5, 6, 0};
        fe.var.blue = (struct fb_bitfield){0, 5, 0};
    } else {
        fe.var.red = (struct fb_bitfield){16, 8, 0};
        fe.var.green = (struct fb_bitfield){8, 8, 0};
        fe.var.blue = (struct fb_bitfield){0, 8, 0};
    }
    fe.fix.visual = FB_VISUAL_TRUECOLOR;
    fe.fix.line_length = (uint32_t)(PW * bpp / 8 + 64); /* padded rows */
    fe.fix.ypanstep = 1;
    fe.len = (size_t)fe.fix.line_length * fe.var.yres_virtual;
    fe.fix.smem_len = (uint32_t)fe.len;
    fe.fd = memfd_create("fbemu", MFD_CLOEXEC);
    assert_true(fe.fd >= 0);
    assert_int_equal(ftruncate(fe.fd, (off_t)fe.len), 0);
    fe.mem = mmap(NULL, fe.len, PROT_READ, MAP_SHARED, fe.fd, 0);
    assert_true(fe.mem != MAP_FAILED);
}

static void fbemu_teardown(void)
{
    munmap(fe.mem, fe.len);
    close(fe.fd);
}

static int fb_open(void *ctx, const char *path, int flags)
{
    if (strcmp(path, "/dev/fb-emulated") == 0) {
        return dup(fe.fd);
    }
    return hal_sys_kernel_ops.open(NULL, path, flags);
}

static bool is_fe(int fd)
{
    struct stat a, b;
    return fstat(fd, &a) == 0 && fstat(fe.fd, &b) == 0 && a.st_ino == b.st_ino && a.st_dev == b.st_dev;
}

static int fb_ioctl(void *ctx, int fd, unsigned long req, void *arg)
{
    if (!is_fe(fd)) {
        return hal_sys_kernel_ops.ioctl(NULL, fd, req, arg);
    }
    switch (req) {
    case FBIOGET_VSCREENINFO:
        memcpy(arg, &fe.var, sizeof fe.var);
        return 0;
    case FBIOGET_FSCREENINFO:
        memcpy(arg, &fe.fix, sizeof fe.fix);
        return 0;
    case FBIOPAN_DISPLAY: {
        const struct fb_var_screeninfo *v = arg;
        if (v->yoffset + fe.var.yres > fe.var.yres_virtual || v->xoffset != 0) {
            errno = EINVAL;
            return -1;
        }
        fe.var.yoffset = v->yoffset;
        fe.pans++;
        return 0;
    }
    case FBIO_WAITFORVSYNC:
        if (fe.no_vsync) {
            errno = ENOTTY;
            return -1;
        }
        fe.vsyncs++;
        return 0;
    default:
        errno = ENOTTY;
        return -1;
    }
}

static const hal_sys_ops *fb_seam(void)
{
    static hal_sys_ops ops;
    ops = hal_sys_kernel_ops;
    ops.open = fb_open;
    ops.ioctl = fb_ioctl;
    return &ops;
}

/* the visible page's pixel (x, y) as the 8-bit grey each channel stands for; fails when
 * the channels disagree */
static unsigned visible_grey(int x, int y, bool rgb565, int bpp)
{
    const uint8_t *row = fe.mem + (size_t)(fe.var.yoffset + (uint32_t)y) * fe.fix.line_length;
    const uint8_t *px = row + (size_t)x * (size_t)(bpp / 8);
    uint32_t v = 0;
    for (int b = 0; b < bpp / 8; b++) {
        v |= (uint32_t)px[b] << (8 * b);
    }
    if (rgb565) {
        return v; /* compared as the packed word */
    }
    unsigned r = (v >> 16) & 255, g = (v >> 8) & 255, bl = v & 255;
    if (r != g || g != bl || (bpp == 32 && (v >> 24) != 0)) {
        fail_msg("pixel (%d, %d) = 0x%08x is not grey", x, y, v);
    }
    return r;
}

static void check_fbdev(int bpp, bool rgb565, int pages, bool vsync)
{
    fbemu_setup(bpp, rgb565, pages);
    fe.no_vsync = !vsync;
    hal_fbdev p;
    hal_fbdev_init(&p, "/dev/fb-emulated");
    p.sys.ops = fb_seam();
    assert_ok(hal_fbdev_open(&p));
    assert_int_equal(p.width, PW);
    assert_int_equal(p.height, PH);
    assert_int_equal(p.pan, pages >= 2);
    pde_pattern pats[32];
    int n;
    assert_ok(pde_pattern_standard_set(PW, pats, 32, &n));
    assert_ok(hal_fbdev_ops.load(&p, pats, n));
    uint8_t want[PW];
    int64_t last = -1;
    for (int k = 0; k < n; k++) {
        int vs = fe.vsyncs;
        assert_int_equal(hal_fbdev_ops.shown_at(&p, k, &(int64_t){0}), HAL_ESTATE);
        assert_ok(hal_fbdev_ops.show(&p, k));
        assert_int_equal(fe.vsyncs, vsync ? vs + 1 : vs);
        if (pages >= 2) {
            assert_int_equal(fe.var.yoffset, (uint32_t)(k % 2 == 0 ? PH : 0)); /* flips pages */
        }
        int64_t t;
        assert_ok(hal_fbdev_ops.shown_at(&p, k, &t));
        assert_true(t >= last);
        last = t;
        for (int y = 0; y < PH; y++) {
            assert_ok(pde_pattern_row_u8(&pats[k], PW, PH, y, (pde_real)2.2, want));
            for (int x = 0; x < PW; x++) {
                unsigned got = visible_grey(x, y, rgb565, bpp);
                unsigned w = rgb565 ? (unsigned)((want[x] >> 3) << 11 | (want[x] >> 2) << 5 | (want[x] >> 3))
                                    : want[x];
                if (got != w) {
                    fail_msg("%d bpp%s, pattern %d, pixel (%d, %d): 0x%x, expected 0x%x", bpp,
                             rgb565 ? " RGB565" : "", k, x, y, got, w);
                }
            }
        }
    }
    assert_ok(hal_fbdev_ops.blank(&p));
    for (int y = 0; y < PH; y += 7) {
        for (int x = 0; x < PW; x++) {
            assert_int_equal(visible_grey(x, y, rgb565, bpp), 0);
        }
    }
    assert_int_equal(hal_fbdev_ops.show(&p, n), HAL_EINVAL);
    hal_fbdev_ops.close(&p);
    assert_int_equal(p.fd, -1);
    fbemu_teardown();
}

static void test_fbdev_shows_every_pattern_pixel_for_pixel(void **state)
{
    check_fbdev(32, false, 2, true);   /* XRGB8888, double buffered with vsync */
    check_fbdev(16, true, 2, true);    /* RGB565 */
    check_fbdev(24, false, 1, false);  /* single page, no vsync ioctl */
}

static void test_fbdev_refusals(void **state)
{
    hal_fbdev p;
    hal_fbdev_init(&p, "/nonexistent/fb9");
    assert_int_equal(hal_fbdev_open(&p), HAL_ENODEV);
    assert_non_null(strstr(p.err, "/nonexistent/fb9"));
    hal_fbdev_init(&p, "/dev/null");
    assert_int_equal(hal_fbdev_open(&p), HAL_ENODEV);
    assert_non_null(strstr(p.err, "not a framebuffer"));
    fbemu_setup(8, false, 1); /* 8-bit pseudo-colour: not something we can show grey on */
    fe.fix.visual = FB_VISUAL_PSEUDOCOLOR;
    hal_fbdev_init(&p, "/dev/fb-emulated");
    p.sys.ops = fb_seam();
    assert_int_equal(hal_fbdev_open(&p), HAL_EINVAL);
    assert_int_equal(p.fd, -1);
    fbemu_teardown();
    /* patterns for a wider projector than the framebuffer */
    fbemu_setup(32, false, 2);
    hal_fbdev_init(&p, "/dev/fb-emulated");
    p.sys.ops = fb_seam();
    assert_ok(hal_fbdev_open(&p));
    pde_pattern g = {.kind = PDE_PATTERN_GRAY, .axis = PDE_AXIS_X, .bit = 8};
    assert_int_equal(hal_fbdev_ops.load(&p, &g, 1), HAL_EINVAL);
    assert_int_equal(hal_fbdev_ops.show(&p, 0), HAL_ESTATE);
    hal_fbdev_ops.close(&p);
    fbemu_teardown();
}

/* ---- emulated DRM ------------------------------------------------------------------------ */
#ifdef HAVE_LIBDRM

#define DRM_FD 777
#define DRM_MAX 80

static struct drmemu {
    struct { bool live; uint8_t *mem; uint64_t size; uint32_t pitch, fb; bool mapped; } buf[DRM_MAX];
    uint32_t next_fb;
    bool pending;
    uint32_t pending_fb;
    uint64_t pending_data;
    uint32_t scanout_fb;
    uint8_t events[4096];
    size_t nev;
    int64_t t_us;
    int flips, flips_while_pending, vblanks;
    bool open;
} de;

static void drm_vblank(void)
{
    de.t_us += 16667;
    de.vblanks++;
    if (de.pending) {
        struct drm_event_vblank vb;
        memset(&vb, 0, sizeof vb);
        vb.base.type = DRM_EVENT_FLIP_COMPLETE;
        vb.base.length = sizeof vb;
        vb.user_data = de.pending_data;
        vb.tv_sec = (uint32_t)(de.t_us / 1000000);
        vb.tv_usec = (uint32_t)(de.t_us % 1000000);
        memcpy(de.events + de.nev, &vb, sizeof vb);
        de.nev += sizeof vb;
        de.scanout_fb = de.pending_fb;
        de.pending = false;
    }
}

static int d_open(void *ctx, const char *path, int flags)
{
    if (strcmp(path, "/dev/dri/emulated") == 0) {
        de.open = true;
        return DRM_FD;
    }
    return hal_sys_kernel_ops.open(NULL, path, flags);
}

static int d_close(void *ctx, int fd)
{
    if (fd == DRM_FD) {
        de.open = false;
        return 0;
    }
    return hal_sys_kernel_ops.close(NULL, fd);
}

static int d_ioctl(void *ctx, int fd, unsigned long req, void *arg)
{
    if (fd != DRM_FD) {
        return hal_sys_kernel_ops.ioctl(NULL, fd, req, arg);
    }
    errno = EINVAL;
    switch (req) {
    case DRM_IOCTL_GET_CAP: {
        struct drm_get_cap *c = arg;
        c->value = c->capability == DRM_CAP_DUMB_BUFFER;
        return 0;
    }
    case DRM_IOCTL_MODE_CREATE_DUMB: {
        struct drm_mode_create_dumb *c = arg;
        for (uint32_t h = 1; h < DRM_MAX; h++) {
            if (!de.buf[h].live) {
                de.buf[h].live = true;
                de.buf[h].pitch = c->width * 4 + 32;
                de.buf[h].size = (uint64_t)de.buf[h].pitch * c->height;
                de.buf[h].mem = calloc(1, (size_t)de.buf[h].size);
                c->handle = h;
                c->pitch = de.buf[h].pitch;
                c->size = de.buf[h].size;
                return 0;
            }
        }
        errno = ENOMEM;
        return -1;
    }
    case DRM_IOCTL_MODE_ADDFB: {
        struct drm_mode_fb_cmd *f = arg;
        if (f->handle >= DRM_MAX || !de.buf[f->handle].live || f->bpp != 32 || f->depth != 24 ||
            f->width != PW || f->height != PH || f->pitch != de.buf[f->handle].pitch) {
            return -1;
        }
        f->fb_id = de.buf[f->handle].fb = 100 + f->handle;
        return 0;
    }
    case DRM_IOCTL_MODE_MAP_DUMB: {
        struct drm_mode_map_dumb *m = arg;
        if (m->handle >= DRM_MAX || !de.buf[m->handle].live) {
            return -1;
        }
        m->offset = (uint64_t)m->handle << 24;
        return 0;
    }
    case DRM_IOCTL_MODE_PAGE_FLIP: {
        struct drm_mode_crtc_page_flip *f = arg;
        if (f->crtc_id != 41 || !(f->flags & DRM_MODE_PAGE_FLIP_EVENT)) {
            return -1;
        }
        if (de.pending) {
            de.flips_while_pending++;
            errno = EBUSY; /* as the kernel: one flip at a time */
            return -1;
        }
        de.pending = true;
        de.pending_fb = f->fb_id;
        de.pending_data = f->user_data;
        de.flips++;
        return 0;
    }
    case DRM_IOCTL_MODE_RMFB: {
        uint32_t *id = arg;
        for (int h = 1; h < DRM_MAX; h++) {
            if (de.buf[h].live && de.buf[h].fb == *id) {
                de.buf[h].fb = 0;
                return 0;
            }
        }
        return -1;
    }
    case DRM_IOCTL_MODE_DESTROY_DUMB: {
        struct drm_mode_destroy_dumb *d = arg;
        if (d->handle >= DRM_MAX || !de.buf[d->handle].live || de.buf[d->handle].mapped) {
            return -1;
        }
        free(de.buf[d->handle].mem);
        memset(&de.buf[d->handle], 0, sizeof de.buf[d->handle]);
        return 0;
    }
    default:
        errno = ENOTTY;
        return -1;
    }
}

static void *d_mmap(void *ctx, void *addr, size_t len, int prot, int flags, int fd, off_t off)
{
    if (fd != DRM_FD) {
        return hal_sys_kernel_ops.mmap(NULL, addr, len, prot, flags, fd, off);
    }
    uint32_t h = (uint32_t)((uint64_t)off >> 24);
    if (h >= DRM_MAX || !de.buf[h].live || len != de.buf[h].size) {
        errno = EINVAL;
        return MAP_FAILED;
    }
    de.buf[h].mapped = true;
    return de.buf[h].mem;
}

static int d_munmap(void *ctx, void *addr, size_t len)
{
    for (int h = 1; h < DRM_MAX; h++) {
        if (de.buf[h].live && de.buf[h].mem == addr) {
            de.buf[h].mapped = false;
            return 0;
        }
    }
    return hal_sys_kernel_ops.munmap(NULL, addr, len);
}

static int d_poll(void *ctx, struct pollfd *fds, nfds_t n, int timeout)
{
    if (n != 1 || fds[0].fd != DRM_FD) {
        return hal_sys_kernel_ops.poll(NULL, fds, n, timeout);
    }
    if (de.nev == 0 && timeout > 0 && de.pending) {
        drm_vblank(); /* a blocking wait lasts until the next vertical blank */
    }
    fds[0].revents = de.nev > 0 ? POLLIN : 0;
    return fds[0].revents != 0;
}

static ssize_t d_read(void *ctx, int fd, void *buf, size_t count)
{
    if (fd != DRM_FD) {
        return hal_sys_kernel_ops.read(NULL, fd, buf, count);
    }
    if (de.nev == 0) {
        errno = EAGAIN;
        return -1;
    }
    size_t n = de.nev <= count ? de.nev : 0;
    memcpy(buf, de.events, n);
    de.nev -= n;
    return (ssize_t)n;
}

static int d_fstat(void *ctx, int fd, struct stat *st)
{
    return hal_sys_kernel_ops.fstat(NULL, fd, st);
}

static const hal_sys_ops drm_seam = {d_open, d_close, d_fstat, d_ioctl, d_mmap, d_munmap, d_poll, d_read};

static void check_buffer_pixels(uint32_t fb_id, const pde_pattern *pat, int k)
{
    int h = (int)fb_id - 100;
    assert_true(h > 0 && h < DRM_MAX && de.buf[h].live);
    uint8_t want[PW];
    for (int y = 0; y < PH; y++) {
        if (pat != NULL) {
            assert_ok(pde_pattern_row_u8(pat, PW, PH, y, (pde_real)2.2, want));
        } else {
            memset(want, 0, sizeof want);
        }
        const uint32_t *row = (const uint32_t *)(const void *)(de.buf[h].mem + (size_t)y * de.buf[h].pitch);
        for (int x = 0; x < PW; x++) {
            uint32_t w = (uint32_t)want[x] * 0x010101u;
            if (row[x] != w) {
                fail_msg("pattern %d, pixel (%d, %d): 0x%08x, expected 0x%08x", k, x, y, row[x], w);
            }
        }
    }
}

static void test_drm_uploads_patterns_and_keeps_flip_bookkeeping(void **state)
{
    memset(&de, 0, sizeof de);
    de.t_us = 5000000;
    hal_drm p;
    hal_drm_init(&p, "/dev/dri/emulated");
    p.sys = (hal_sys){&drm_seam, NULL};
    p.crtc_id = 41; /* given: no mode setting (that needs hardware) */
    p.width = PW;
    p.height = PH;
    assert_ok(hal_drm_open(&p));
    pde_pattern pats[32];
    int n;
    assert_ok(pde_pattern_standard_set(PW, pats, 32, &n));
    assert_ok(hal_drm_ops.load(&p, pats, n));
    assert_int_equal(p.nbuf, n + 1); /* one per pattern and a black one */
    for (int k = 0; k < n; k++) {
        check_buffer_pixels(p.buf[k].fb_id, &pats[k], k);
    }
    check_buffer_pixels(p.buf[n].fb_id, NULL, -1);
    int64_t t;
    for (int k = 0; k < n; k++) {
        assert_ok(hal_drm_ops.show(&p, k));
        assert_true(de.pending);
        assert_int_equal(de.pending_fb, p.buf[k].fb_id);
        /* not on glass before the flip's event */
        assert_int_equal(hal_drm_ops.shown_at(&p, k, &t), HAL_ESTATE);
        if (k % 3 != 2) {
            drm_vblank();
            assert_ok(hal_drm_ops.shown_at(&p, k, &t));
            assert_int_equal(t, de.t_us);
            assert_int_equal(de.scanout_fb, p.buf[k].fb_id);
        }
        /* k % 3 == 2: the next show finds the flip pending and waits for its event */
    }
    assert_ok(hal_drm_ops.blank(&p));
    drm_vblank();
    assert_ok(hal_drm_ops.shown_at(&p, n - 1, &t));
    assert_int_equal(de.scanout_fb, p.buf[n].fb_id);
    assert_int_equal(de.flips, n + 1);
    assert_int_equal(de.flips_while_pending, 0);
    assert_int_equal((int)p.events, n + 1);
    assert_int_equal(hal_drm_ops.show(&p, n), HAL_EINVAL);
    hal_drm_ops.close(&p);
    for (int h = 0; h < DRM_MAX; h++) {
        assert_false(de.buf[h].live); /* unmapped, removed and destroyed */
    }
    assert_false(de.open);
}

static void test_drm_refusals(void **state)
{
    memset(&de, 0, sizeof de);
    hal_drm p;
    hal_drm_init(&p, "/nonexistent/card9");
    assert_int_equal(hal_drm_open(&p), HAL_ENODEV);
    hal_drm_init(&p, "/dev/null");
    assert_int_equal(hal_drm_open(&p), HAL_ENODEV);
    assert_non_null(strstr(p.err, "not a DRM device"));
    hal_projector pr;
    int w, h;
    char err[256];
    assert_int_equal(hal_projector_open("vga:/dev/x", &pr, &w, &h, err, sizeof err), HAL_EINVAL);
    assert_non_null(strstr(err, "fb:/dev/fbN"));
    assert_int_equal(hal_projector_open("fb:/nonexistent/fb3", &pr, &w, &h, err, sizeof err), HAL_ENODEV);
    assert_int_equal(hal_projector_open("drm:/nonexistent/card3", &pr, &w, &h, err, sizeof err), HAL_ENODEV);
}

#else
static void test_drm_uploads_patterns_and_keeps_flip_bookkeeping(void **state)
{
    skip(); /* built without libdrm */
}

static void test_drm_refusals(void **state)
{
    skip();
}
#endif

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fbdev_shows_every_pattern_pixel_for_pixel),
        cmocka_unit_test(test_fbdev_refusals),
        cmocka_unit_test(test_drm_uploads_patterns_and_keeps_flip_bookkeeping),
        cmocka_unit_test(test_drm_refusals),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
