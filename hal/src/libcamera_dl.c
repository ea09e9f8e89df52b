/*
 * hal/libcamera.h in a build with libcamera: the shim (hal/src/libcamera/shim.cpp, its
 * own shared object, HAL_LCSHIM_FILE) is loaded on the first call that needs it, so a
 * process that never opens a libcamera camera never loads libcamera (shim.h). Where it
 * is looked for, in order: $WOUNDSCAN_LIBCAMERA_SHIM (a file); ../lib/ beside the
 * program (bin/ and lib/ of the build directory or of an installed tree); the build's
 * own lib/ (HAL_LCSHIM_BUILD_DIR, set by the Makefile, for the tests' programs). When
 * none loads, every call fails as a build without libcamera would, naming the reason.
 */
#include "hal/libcamera.h"

#ifdef HAVE_LIBCAMERA

#include "libcamera/shim.h"

#include <dlfcn.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const hal_lcshim *g_shim;
static char g_why[512];

static const hal_lcshim *try_file(const char *path)
{
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (h == NULL) {
        snprintf(g_why, sizeof g_why, "the libcamera shim did not load: %s", dlerror());
        return NULL;
    }
    hal_lcshim_get_fn get;
    void *sym = dlsym(h, HAL_LCSHIM_ENTRY);
    memcpy(&get, &sym, sizeof get); /* a data pointer to a function pointer, as POSIX allows */
    const hal_lcshim *t = sym != NULL ? get() : NULL;
    if (t == NULL) {
        snprintf(g_why, sizeof g_why, "%s has no %s", path, HAL_LCSHIM_ENTRY);
        dlclose(h);
    }
    return t; /* kept loaded for the process */
}

/* the shim, loaded once; NULL with the reason in err */
static const hal_lcshim *shim(char *err, size_t errlen)
{
    if (g_shim != NULL) {
        return g_shim;
    }
    char path[PATH_MAX + 64];
    const char *env = getenv("WOUNDSCAN_LIBCAMERA_SHIM");
    if (env != NULL && env[0] != '\0') {
        g_shim = try_file(env);
    }
    char exe[PATH_MAX];
    ssize_t n = g_shim == NULL ? readlink("/proc/self/exe", exe, sizeof exe - 1) : -1;
    if (n > 0) {
        exe[n] = '\0';
        char *slash = strrchr(exe, '/');
        if (slash != NULL) {
            *slash = '\0';
            snprintf(path, sizeof path, "%s/../lib/%s", exe, HAL_LCSHIM_FILE);
            g_shim = try_file(path);
        }
    }
#ifdef HAL_LCSHIM_BUILD_DIR
    if (g_shim == NULL) {
        snprintf(path, sizeof path, "%s/%s", HAL_LCSHIM_BUILD_DIR, HAL_LCSHIM_FILE);
        g_shim = try_file(path);
    }
#endif
    if (g_shim == NULL && err != NULL && errlen > 0) {
        snprintf(err, errlen, "%s", g_why);
    }
    return g_shim;
}

bool hal_libcamera_available(void)
{
    return true;
}

int hal_libcamera_list(void (*fn)(void *ctx, const char *id, const char *model), void *ctx,
                       char *err, size_t errlen)
{
    const hal_lcshim *s = shim(err, errlen);
    return s != NULL ? s->list(fn, ctx, err, errlen) : HAL_ENODEV;
}

int hal_libcamera_create(const char *id, hal_libcamera **out, char *err, size_t errlen)
{
    *out = NULL;
    const hal_lcshim *s = shim(err, errlen);
    return s != NULL ? s->create(id, out, err, errlen) : HAL_ENODEV;
}

/* a context exists only when the shim is loaded (hal_libcamera_create) */
void hal_libcamera_destroy(hal_libcamera *c)
{
    if (c != NULL && g_shim != NULL) {
        g_shim->destroy(c);
    }
}

const char *hal_libcamera_error(const hal_libcamera *c)
{
    return c != NULL && g_shim != NULL ? g_shim->error(c) : "";
}

static int dl_open(void *ctx, hal_camera_format *want)
{
    return g_shim->ops->open(ctx, want);
}

static int dl_exposure(void *ctx, uint32_t exposure_us, float gain)
{
    return g_shim->ops->set_exposure(ctx, exposure_us, gain);
}

static int dl_start(void *ctx, int n)
{
    return g_shim->ops->start(ctx, n);
}

static int dl_dequeue(void *ctx, hal_frame *f, int timeout_ms)
{
    return g_shim->ops->dequeue(ctx, f, timeout_ms);
}

static int dl_requeue(void *ctx, const hal_frame *f)
{
    return g_shim->ops->requeue(ctx, f);
}

static int dl_stop(void *ctx)
{
    return g_shim->ops->stop(ctx);
}

static void dl_close(void *ctx)
{
    g_shim->ops->close(ctx);
}

/* ctx is a hal_libcamera, so the shim is loaded whenever these are called */
const hal_camera_ops hal_libcamera_ops = {dl_open, dl_exposure, dl_start, dl_dequeue,
                                          dl_requeue, dl_stop, dl_close, NULL, NULL};

#else
typedef int hal_libcamera_dl_is_empty; /* no libcamera: hal/src/libcamera_none.c */
#endif
