/*
 * `woundscan devices [--dev DIR]`: what this machine has for a scanner: V4L2 capture
 * nodes (DIR/video*) with their formats, libcamera cameras, framebuffers (DIR/fb*) and
 * DRM connectors (DIR/dri/card*). DIR is /dev unless given. Prints "none found" and
 * exits 0 when there is nothing.
 */
#include "fw/cmd_hw.h"
#include "hal/libcamera.h"
#include "hal/v4l2.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <linux/fb.h>
#include <linux/videodev2.h>
#ifdef HAVE_LIBDRM
#include <xf86drm.h>
#include <xf86drmMode.h>
#endif

const char fw_cmd_hw_usage[] =
    "       woundscan measure v4l2:/dev/videoN --calibration FILE --projector fb:/dev/fbN|drm:/dev/dri/cardN\n"
    "                 [--latency-us N] [--save-capture DIR] (also on any device)\n"
    "       woundscan devices [--dev DIR]\n"
    "       woundscan calibrate-latency DEVICE [--calibration FILE] [--projector SPEC] [--flashes N] [--save]\n";

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* the sorted names in dir starting with prefix (at most 64) */
static int list_nodes(const char *dir, const char *prefix, char names[64][256])
{
    DIR *d = opendir(dir);
    if (d == NULL) {
        return 0;
    }
    char *ptr[64];
    int n = 0;
    for (struct dirent *e = readdir(d); e != NULL && n < 64; e = readdir(d)) {
        if (strncmp(e->d_name, prefix, strlen(prefix)) == 0) {
            snprintf(names[n], 256, "%s/%s", dir, e->d_name);
            ptr[n] = names[n];
            n++;
        }
    }
    closedir(d);
    qsort(ptr, (size_t)n, sizeof ptr[0], cmp_str);
    char tmp[64][256];
    for (int i = 0; i < n; i++) {
        memcpy(tmp[i], ptr[i], 256);
    }
    memcpy(names, tmp, sizeof tmp[0] * (size_t)n);
    return n;
}

static int v4l2_nodes(const char *dev)
{
    static char names[64][256];
    int n = list_nodes(dev, "video", names), found = 0;
    for (int i = 0; i < n; i++) {
        int fd = open(names[i], O_RDWR | O_NONBLOCK | O_CLOEXEC);
        struct v4l2_capability cap;
        memset(&cap, 0, sizeof cap);
        if (fd < 0 || ioctl(fd, VIDIOC_QUERYCAP, &cap) != 0) {
            if (fd >= 0) {
                close(fd);
            }
            continue;
        }
        uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
        if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) {
            close(fd);
            continue;
        }
        printf("v4l2:%s  %s (%s)%s, formats:", names[i], (const char *)cap.card, (const char *)cap.driver,
               (caps & V4L2_CAP_STREAMING) ? "" : " without streaming I/O");
        int usable = 0;
        for (uint32_t k = 0; k < 64; k++) {
            struct v4l2_fmtdesc d;
            memset(&d, 0, sizeof d);
            d.index = k;
            d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
            if (ioctl(fd, VIDIOC_ENUM_FMT, &d) != 0) {
                break;
            }
            char cc[5];
            for (int b = 0; b < 4; b++) {
                char c = (char)((d.pixelformat >> (8 * b)) & 0xff);
                cc[b] = c >= 32 && c < 127 ? c : '?';
            }
            cc[4] = '\0';
            bool ours = hal_v4l2_format_from_fourcc(d.pixelformat, NULL, NULL) == 0;
            usable += ours;
            printf(" %s%s", cc, ours ? "" : "(not read)");
        }
        printf("%s\n", usable ? "" : "  -- none that woundscan reads");
        close(fd);
        found++;
    }
    return found;
}

static int fb_nodes(const char *dev)
{
    static char names[64][256];
    int n = list_nodes(dev, "fb", names), found = 0;
    for (int i = 0; i < n; i++) {
        int fd = open(names[i], O_RDWR | O_CLOEXEC);
        struct fb_var_screeninfo var;
        if (fd < 0 || ioctl(fd, FBIOGET_VSCREENINFO, &var) != 0) {
            if (fd >= 0) {
                close(fd);
            }
            continue;
        }
        printf("fb:%s  framebuffer %ux%u, %u bits per pixel%s\n", names[i], var.xres, var.yres,
               var.bits_per_pixel, var.yres_virtual >= 2 * var.yres ? ", double buffered" : "");
        close(fd);
        found++;
    }
    return found;
}

static int drm_nodes(const char *dev)
{
    int found = 0;
#ifdef HAVE_LIBDRM
    static char names[64][256];
    char dri[300];
    snprintf(dri, sizeof dri, "%s/dri", dev);
    int n = list_nodes(dri, "card", names);
    for (int i = 0; i < n; i++) {
        int fd = open(names[i], O_RDWR | O_CLOEXEC);
        drmModeRes *res = fd >= 0 ? drmModeGetResources(fd) : NULL;
        for (int c = 0; res != NULL && c < res->count_connectors; c++) {
            drmModeConnector *con = drmModeGetConnector(fd, res->connectors[c]);
            if (con == NULL) {
                continue;
            }
            const char *type = drmModeGetConnectorTypeName(con->connector_type);
            printf("drm:%s  connector %s-%u, %s", names[i], type != NULL ? type : "unknown",
                   con->connector_type_id,
                   con->connection == DRM_MODE_CONNECTED ? "connected" : "not connected");
            if (con->connection == DRM_MODE_CONNECTED && con->count_modes > 0) {
                printf(", %ux%u@%u", con->modes[0].hdisplay, con->modes[0].vdisplay, con->modes[0].vrefresh);
            }
            printf("\n");
            drmModeFreeConnector(con);
            found++;
        }
        drmModeFreeResources(res);
        if (fd >= 0) {
            close(fd);
        }
    }
#else
    (void)dev;
#endif
    return found;
}

static void print_camera(void *ctx, const char *id, const char *model)
{
    int *found = ctx;
    printf("libcamera:%s  %s\n", id, model);
    (*found)++;
}

int fw_cmd_devices(int argc, char **argv)
{
    const char *dev = "/dev";
    for (int i = 2; i < argc; i++) {
        if (strcmp(argv[i], "--dev") == 0 && i + 1 < argc) {
            dev = argv[++i];
        } else {
            fprintf(stderr, "woundscan: devices: unexpected argument '%s' (woundscan --help)\n", argv[i]);
            return 2;
        }
    }
    int found = v4l2_nodes(dev);
    char err[256] = "";
    int cams = 0;
    if (hal_libcamera_list(print_camera, &cams, err, sizeof err) != 0 && err[0] != '\0') {
        printf("libcamera: %s\n", err);
    }
    found += cams + fb_nodes(dev) + drm_nodes(dev);
    if (found == 0) {
        printf("none found\n");
    }
    return 0;
}
