/*
 * The DRM/KMS projector (hal/projector.h): dumb buffers, one per pattern, and page
 * flips with events, from the kernel's DRM uAPI (drm.h, drm_mode.h as libdrm installs
 * them). Pattern upload, flips and events go through the system-call seam; mode
 * setting (finding a connected output and setting its CRTC) uses libdrm's drmMode*
 * calls on the real descriptor, so it needs hardware.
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

#include "pdecore/pattern.h"

#ifdef HAVE_LIBDRM
#include <drm.h>
#include <drm_mode.h>
#include <xf86drm.h>
#include <xf86drmMode.h>
#endif

#define dfail(p, code, ...) hal_fail((p)->err, sizeof (p)->err, (code), __VA_ARGS__)

void hal_drm_init(hal_drm *p, const char *device)
{
    memset(p, 0, sizeof *p);
    snprintf(p->device, sizeof p->device, "%s", device != NULL ? device : "");
    p->gamma = 2.2;
    p->sys = hal_sys_kernel();
    p->clock.ops = &hal_clock_monotonic_ops;
    p->fd = -1;
    p->pending = p->front = -1;
}

#ifdef HAVE_LIBDRM

#define SYS(call, ...) p->sys.ops->call(p->sys.ctx, __VA_ARGS__)

/* The first connected connector's preferred mode and a CRTC for it (libdrm). */
static int modeset_find(hal_drm *p)
{
    drmModeRes *res = drmModeGetResources(p->fd);
    if (res == NULL) {
        return dfail(p, HAL_ENODEV, "%s: not a KMS device (drmModeGetResources: %s)", p->device,
                     strerror(errno));
    }
    int rc = dfail(p, HAL_ENODEV, "%s: no connected output with a mode", p->device);
    for (int i = 0; i < res->count_connectors && p->crtc_id == 0; i++) {
        drmModeConnector *c = drmModeGetConnector(p->fd, res->connectors[i]);
        if (c == NULL) {
            continue;
        }
        if (c->connection == DRM_MODE_CONNECTED && c->count_modes > 0) {
            int m = 0;
            for (int j = 0; j < c->count_modes; j++) {
                if (c->modes[j].type & DRM_MODE_TYPE_PREFERRED) {
                    m = j;
                    break;
                }
            }
            uint32_t crtc = 0;
            drmModeEncoder *enc = c->encoder_id ? drmModeGetEncoder(p->fd, c->encoder_id) : NULL;
            if (enc != NULL && enc->crtc_id != 0) {
                crtc = enc->crtc_id;
            }
            drmModeFreeEncoder(enc);
            for (int e = 0; e < c->count_encoders && crtc == 0; e++) {
                drmModeEncoder *en = drmModeGetEncoder(p->fd, c->encoders[e]);
                for (int k = 0; en != NULL && k < res->count_crtcs && crtc == 0; k++) {
                    if (en->possible_crtcs & (1u << k)) {
                        crtc = res->crtcs[k];
                    }
                }
                drmModeFreeEncoder(en);
            }
            drmModeModeInfo *mode = malloc(sizeof *mode);
            if (crtc != 0 && mode != NULL) {
                *mode = c->modes[m];
                p->mode = mode;
                p->crtc_id = crtc;
                p->connector_id = c->connector_id;
                p->width = mode->hdisplay;
                p->height = mode->vdisplay;
                rc = 0;
            } else {
                free(mode);
            }
        }
        drmModeFreeConnector(c);
    }
    drmModeFreeResources(res);
    return rc;
}

int hal_drm_open(hal_drm *p)
{
    if (p->fd >= 0) {
        return dfail(p, HAL_EBUSY, "%s: already open", p->device);
    }
    int fd = SYS(open, p->device, O_RDWR | O_CLOEXEC | O_NONBLOCK);
    if (fd < 0) {
        int e = errno;
        return dfail(p, e == ENOENT || e == ENODEV || e == ENXIO ? HAL_ENODEV : HAL_EIO,
                     "%s: cannot open: %s", p->device, strerror(e));
    }
    p->fd = fd;
    struct drm_get_cap cap = {DRM_CAP_DUMB_BUFFER, 0};
    if (hal_sys_xioctl(p->sys, fd, DRM_IOCTL_GET_CAP, &cap) < 0 || cap.value == 0) {
        SYS(close, fd);
        p->fd = -1;
        return dfail(p, HAL_ENODEV, "%s: not a DRM device with dumb buffers", p->device);
    }
    if (p->crtc_id == 0) {
        int rc = modeset_find(p);
        if (rc) {
            SYS(close, fd);
            p->fd = -1;
            return rc;
        }
    } else if (p->width < 1 || p->height < 1) {
        SYS(close, fd);
        p->fd = -1;
        return dfail(p, HAL_EINVAL, "%s: a CRTC given without the mode's size", p->device);
    }
    p->pending = p->front = -1;
    return 0;
}

static void free_buffers(hal_drm *p)
{
    for (int i = 0; i < p->nbuf; i++) {
        hal_drm_buffer *b = &p->buf[i];
        if (b->map != NULL) {
            SYS(munmap, b->map, (size_t)b->size);
        }
        if (b->fb_id != 0) {
            uint32_t id = b->fb_id;
            (void)hal_sys_xioctl(p->sys, p->fd, DRM_IOCTL_MODE_RMFB, &id);
        }
        if (b->handle != 0) {
            struct drm_mode_destroy_dumb d = {b->handle};
            (void)hal_sys_xioctl(p->sys, p->fd, DRM_IOCTL_MODE_DESTROY_DUMB, &d);
        }
        memset(b, 0, sizeof *b);
    }
    p->nbuf = 0;
    p->count = 0;
}

static int make_buffer(hal_drm *p, hal_drm_buffer *b)
{
    struct drm_mode_create_dumb c;
    memset(&c, 0, sizeof c);
    c.width = (uint32_t)p->width;
    c.height = (uint32_t)p->height;
    c.bpp = 32;
    if (hal_sys_xioctl(p->sys, p->fd, DRM_IOCTL_MODE_CREATE_DUMB, &c) < 0) {
        return dfail(p, errno == ENOMEM ? HAL_ENOMEM : HAL_EIO, "%s: DRM_IOCTL_MODE_CREATE_DUMB: %s",
                     p->device, strerror(errno));
    }
    b->handle = c.handle;
    b->pitch = c.pitch;
    b->size = c.size;
    if (c.pitch < 4u * c.width || c.size < (uint64_t)c.pitch * c.height) {
        return dfail(p, HAL_EIO, "%s: a dumb buffer of %llu bytes, pitch %u, for %dx%d", p->device,
                     (unsigned long long)c.size, c.pitch, p->width, p->height);
    }
    struct drm_mode_fb_cmd f;
    memset(&f, 0, sizeof f);
    f.width = c.width;
    f.height = c.height;
    f.pitch = c.pitch;
    f.bpp = 32;
    f.depth = 24;
    f.handle = c.handle;
    if (hal_sys_xioctl(p->sys, p->fd, DRM_IOCTL_MODE_ADDFB, &f) < 0) {
        return dfail(p, HAL_EIO, "%s: DRM_IOCTL_MODE_ADDFB: %s", p->device, strerror(errno));
    }
    b->fb_id = f.fb_id;
    struct drm_mode_map_dumb m;
    memset(&m, 0, sizeof m);
    m.handle = c.handle;
    if (hal_sys_xioctl(p->sys, p->fd, DRM_IOCTL_MODE_MAP_DUMB, &m) < 0) {
        return dfail(p, HAL_EIO, "%s: DRM_IOCTL_MODE_MAP_DUMB: %s", p->device, strerror(errno));
    }
    void *map = SYS(mmap, NULL, (size_t)c.size, PROT_READ | PROT_WRITE, MAP_SHARED, p->fd, (off_t)m.offset);
    if (map == MAP_FAILED) {
        return dfail(p, HAL_ENOMEM, "%s: mmap of a dumb buffer: %s", p->device, strerror(errno));
    }
    b->map = map;
    return 0;
}

static int d_load(void *ctx, const pde_pattern *patterns, int count)
{
    hal_drm *p = ctx;
    if (p->fd < 0) {
        return HAL_ESTATE;
    }
    if (patterns == NULL || count < 1 || count > HAL_PROJECTOR_MAX_PATTERNS) {
        return dfail(p, HAL_EINVAL, "%s: %d patterns; 1 to %d", p->device, count, HAL_PROJECTOR_MAX_PATTERNS);
    }
    if (p->flip_pending) {
        return dfail(p, HAL_EBUSY, "%s: a page flip is pending", p->device);
    }
    if (p->front >= 0 || p->crtc_set) {
        /* the buffer on screen is about to go: nothing is shown until the next flip */
        p->front = -1;
    }
    free_buffers(p);
    uint8_t *row = malloc((size_t)p->width);
    if (row == NULL) {
        return dfail(p, HAL_ENOMEM, "%s: out of memory", p->device);
    }
    int rc = 0;
    for (int k = 0; k <= count && rc == 0; k++) {
        hal_drm_buffer *b = &p->buf[k];
        p->nbuf = k + 1;
        rc = make_buffer(p, b);
        for (int y = 0; y < p->height && rc == 0; y++) {
            if (k < count) {
                if (pde_pattern_row_u8(&patterns[k], p->width, p->height, y, (pde_real)p->gamma, row) != 0) {
                    rc = dfail(p, HAL_EINVAL, "%s: pattern %d does not fit a %dx%d output", p->device, k,
                               p->width, p->height);
                    break;
                }
            } else {
                memset(row, 0, (size_t)p->width);
            }
            uint32_t *dst = (uint32_t *)(void *)(b->map + (size_t)y * b->pitch);
            for (int x = 0; x < p->width; x++) {
                uint32_t v = row[x];
                dst[x] = v << 16 | v << 8 | v; /* XRGB8888 grey */
            }
        }
    }
    free(row);
    if (rc) {
        free_buffers(p);
        return rc;
    }
    p->count = count;
    for (int k = 0; k <= HAL_PROJECTOR_MAX_PATTERNS; k++) {
        p->shown[k] = -1;
    }
#ifdef HAVE_LIBDRM
    if (p->mode != NULL && !p->crtc_set) {
        /* mode setting: hardware only (the emulated device in the tests gives its CRTC) */
        if (drmModeSetCrtc(p->fd, p->crtc_id, p->buf[count].fb_id, 0, 0, &p->connector_id, 1,
                           (drmModeModeInfo *)p->mode) != 0) {
            int e = errno;
            free_buffers(p);
            return dfail(p, HAL_EIO, "%s: drmModeSetCrtc: %s", p->device, strerror(e));
        }
        p->crtc_set = true;
        p->front = count;
    }
#endif
    return 0;
}

/* Reads the events that are there (waiting up to timeout_ms for the first when a flip
 * is pending). Returns 0, HAL_ETIMEDOUT or HAL_EIO. */
static int read_events(hal_drm *p, int timeout_ms)
{
    for (;;) {
        struct pollfd pfd = {p->fd, POLLIN, 0};
        int r = SYS(poll, &pfd, 1, p->flip_pending ? timeout_ms : 0);
        if (r < 0) {
            if (errno == EINTR) {
                continue;
            }
            return dfail(p, HAL_EIO, "%s: poll: %s", p->device, strerror(errno));
        }
        if (r == 0 || !(pfd.revents & POLLIN)) {
            return p->flip_pending && timeout_ms > 0
                       ? dfail(p, HAL_ETIMEDOUT, "%s: no page-flip event in %d ms", p->device, timeout_ms)
                       : 0;
        }
        char buf[1024];
        ssize_t n = SYS(read, p->fd, buf, sizeof buf);
        if (n < 0) {
            if (errno == EAGAIN || errno == EINTR) {
                return 0;
            }
            return dfail(p, HAL_EIO, "%s: reading events: %s", p->device, strerror(errno));
        }
        for (ssize_t off = 0; off + (ssize_t)sizeof(struct drm_event) <= n;) {
            struct drm_event ev;
            memcpy(&ev, buf + off, sizeof ev);
            if (ev.length < sizeof ev || off + (ssize_t)ev.length > n) {
                return dfail(p, HAL_EIO, "%s: a malformed DRM event", p->device);
            }
            if (ev.type == DRM_EVENT_FLIP_COMPLETE && ev.length >= sizeof(struct drm_event_vblank)) {
                struct drm_event_vblank vb;
                memcpy(&vb, buf + off, sizeof vb);
                int k = (int)vb.user_data;
                if (p->flip_pending && k == p->pending) {
                    p->flip_pending = false;
                    p->front = k;
                    p->shown[k] = (int64_t)vb.tv_sec * 1000000 + (int64_t)vb.tv_usec;
                    p->events++;
                }
            }
            off += ev.length;
        }
        if (!p->flip_pending) {
            timeout_ms = 0;
        }
    }
}

static int flip_to(hal_drm *p, int k)
{
    if (p->flip_pending) {
        int rc = read_events(p, 100);
        if (rc) {
            return rc;
        }
    }
    struct drm_mode_crtc_page_flip f;
    memset(&f, 0, sizeof f);
    f.crtc_id = p->crtc_id;
    f.fb_id = p->buf[k].fb_id;
    f.flags = DRM_MODE_PAGE_FLIP_EVENT;
    f.user_data = (uint64_t)k;
    if (hal_sys_xioctl(p->sys, p->fd, DRM_IOCTL_MODE_PAGE_FLIP, &f) < 0) {
        return dfail(p, HAL_EIO, "%s: DRM_IOCTL_MODE_PAGE_FLIP: %s", p->device, strerror(errno));
    }
    p->flip_pending = true;
    p->pending = k;
    p->shown[k] = -1;
    p->flips++;
    return 0;
}

static int d_show(void *ctx, int k)
{
    hal_drm *p = ctx;
    if (p->fd < 0 || p->count == 0) {
        return HAL_ESTATE;
    }
    if (k < 0 || k >= p->count) {
        return HAL_EINVAL;
    }
    return flip_to(p, k);
}

static int d_blank(void *ctx)
{
    hal_drm *p = ctx;
    if (p->fd < 0 || p->count == 0) {
        return HAL_ESTATE;
    }
    return flip_to(p, p->count);
}

static int d_shown_at(void *ctx, int k, int64_t *t_us)
{
    hal_drm *p = ctx;
    if (k < 0 || k >= p->count || t_us == NULL) {
        return HAL_EINVAL;
    }
    int rc = read_events(p, 0);
    return rc ? rc : hal_shown_at(p->shown, p->count, k, t_us);
}

static void d_close(void *ctx)
{
    hal_drm *p = ctx;
    if (p->fd < 0) {
        return;
    }
    if (p->flip_pending) {
        (void)read_events(p, 100);
    }
    free_buffers(p);
    SYS(close, p->fd);
    p->fd = -1;
    free(p->mode);
    p->mode = NULL;
}

#else /* no libdrm at build time */

int hal_drm_open(hal_drm *p)
{
    return dfail(p, HAL_ENODEV, "%s: this build has no DRM support (libdrm was not found)", p->device);
}

static int d_load(void *ctx, const pde_pattern *patterns, int count)
{
    (void)ctx, (void)patterns, (void)count;
    return HAL_ESTATE;
}

static int d_show(void *ctx, int k)
{
    (void)ctx, (void)k;
    return HAL_ESTATE;
}

static int d_blank(void *ctx)
{
    (void)ctx;
    return HAL_ESTATE;
}

static int d_shown_at(void *ctx, int k, int64_t *t_us)
{
    (void)ctx, (void)k, (void)t_us;
    return HAL_ESTATE;
}

static void d_close(void *ctx)
{
    (void)ctx;
}

#endif

const hal_projector_ops hal_drm_ops = {d_load, d_show, d_blank, d_shown_at, d_close};

/* ---- "fb:..." and "drm:..." ------------------------------------------------------------- */

int hal_projector_open(const char *spec, hal_projector *proj, int *width, int *height, char *err,
                       size_t errlen)
{
    if (strncmp(spec, "fb:", 3) == 0) {
        hal_fbdev *p = malloc(sizeof *p);
        if (p == NULL) {
            return HAL_ENOMEM;
        }
        hal_fbdev_init(p, spec + 3);
        int rc = hal_fbdev_open(p);
        if (rc) {
            snprintf(err, errlen, "%s", p->err);
            free(p);
            return rc;
        }
        proj->ops = &hal_fbdev_ops;
        proj->ctx = p;
        *width = p->width;
        *height = p->height;
        return 0;
    }
    if (strncmp(spec, "drm:", 4) == 0) {
        hal_drm *p = malloc(sizeof *p);
        if (p == NULL) {
            return HAL_ENOMEM;
        }
        hal_drm_init(p, spec + 4);
        int rc = hal_drm_open(p);
        if (rc) {
            snprintf(err, errlen, "%s", p->err);
            free(p);
            return rc;
        }
        proj->ops = &hal_drm_ops;
        proj->ctx = p;
        *width = p->width;
        *height = p->height;
        return 0;
    }
    snprintf(err, errlen, "projector '%s': expected fb:/dev/fbN or drm:/dev/dri/cardN", spec);
    return HAL_EINVAL;
}

void hal_projector_free(hal_projector *proj)
{
    free(proj->ctx);
    proj->ctx = NULL;
    proj->ops = NULL;
}
