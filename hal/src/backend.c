/*
 * The registry of named HAL backends.
 */
#include "hal/backend.h"

#include <stdio.h>
#include <string.h>

#define MAX_BACKENDS 16

static const hal_backend *registry[MAX_BACKENDS];
static int nregistered;

void hal_backend_register(const hal_backend *backend)
{
    if (backend != NULL && nregistered < MAX_BACKENDS && hal_backend_find(backend->name) == NULL) {
        registry[nregistered++] = backend;
    }
}

const hal_backend *hal_backend_find(const char *name)
{
    for (int i = 0; i < nregistered; i++) {
        if (strcmp(registry[i]->name, name) == 0) {
            return registry[i];
        }
    }
    return NULL;
}

const hal_backend *hal_backend_at(int i)
{
    return i >= 0 && i < nregistered ? registry[i] : NULL;
}

int hal_device_open(const char *spec, hal_device *dev, const hal_backend **backend,
                    char *err, size_t errlen)
{
    char name[64];
    const char *colon = strchr(spec, ':');
    size_t n = colon != NULL ? (size_t)(colon - spec) : strlen(spec);
    if (n == 0 || n >= sizeof name) {
        snprintf(err, errlen, "device '%s': expected NAME:ARGUMENT", spec);
        return HAL_EINVAL;
    }
    memcpy(name, spec, n);
    name[n] = '\0';
    const hal_backend *b = hal_backend_find(name);
    if (b == NULL) {
        snprintf(err, errlen, "device '%s': no backend named '%s' in this build", spec, name);
        return HAL_ENODEV;
    }
    memset(dev, 0, sizeof *dev);
    int rc = b->open(colon != NULL ? colon + 1 : "", dev, err, errlen);
    if (rc == 0 && backend != NULL) {
        *backend = b;
    }
    return rc;
}
