/*
 * Outline files (fw/outline.h).
 */
#include "fw/outline.h"
#include "fw/status.h"
#include "hal/capture.h"
#include "hal/text.h"

#include <errno.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define OUTLINE_MAX_BYTES (64u << 20)

int fw_outline_parse(const char *text, size_t n, const char *name, double **xy, int *count,
                     char *err, size_t errlen)
{
    *xy = NULL;
    cJSON *j = NULL;
    if (hal_json_parse(text, n, name, &j, err, errlen) != 0) {
        return FW_EUSAGE;
    }
    int npts = cJSON_IsArray(j) ? cJSON_GetArraySize(j) : -1;
    if (npts < 3 || npts > HAL_CAPTURE_MAX_POLYGON) {
        cJSON_Delete(j);
        snprintf(err, errlen, "%s: expected a JSON array of 3 to %d [x, y] points", name,
                 HAL_CAPTURE_MAX_POLYGON);
        return FW_EUSAGE;
    }
    double *pts = malloc(2 * (size_t)npts * sizeof *pts);
    if (pts == NULL) {
        cJSON_Delete(j);
        snprintf(err, errlen, "%s: out of memory for %d points", name, npts);
        return FW_ENOMEM;
    }
    int i = 0;
    for (const cJSON *p = j->child; p != NULL; p = p->next, i++) {
        const cJSON *x = cJSON_GetArrayItem(p, 0), *y = cJSON_GetArrayItem(p, 1);
        if (!cJSON_IsArray(p) || cJSON_GetArraySize(p) != 2 || !hal_json_finite(x) ||
            !hal_json_finite(y)) {
            snprintf(err, errlen, "%s: point %d: expected [x, y] with two finite numbers", name, i);
            free(pts);
            cJSON_Delete(j);
            return FW_EUSAGE;
        }
        pts[2 * i] = x->valuedouble;
        pts[2 * i + 1] = y->valuedouble;
    }
    cJSON_Delete(j);
    *xy = pts;
    *count = npts;
    return 0;
}

int fw_outline_read(const char *path, double **xy, int *count, char *err, size_t errlen)
{
    *xy = NULL;
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        return FW_EIO;
    }
    char *text = NULL;
    size_t len = 0, cap = 0;
    bool bad = false;
    for (;;) {
        if (len + 4096 + 1 > cap) {
            cap = cap ? 2 * cap : 8192;
            char *t = cap <= OUTLINE_MAX_BYTES ? realloc(text, cap) : NULL;
            if (t == NULL) {
                bad = true;
                break;
            }
            text = t;
        }
        size_t got = fread(text + len, 1, 4096, f);
        len += got;
        if (got == 0) {
            bad = ferror(f) != 0;
            break;
        }
    }
    fclose(f);
    if (bad) {
        free(text);
        snprintf(err, errlen, "%s: cannot be read (or larger than %u MiB)", path,
                 OUTLINE_MAX_BYTES >> 20);
        return FW_EIO;
    }
    text[len] = '\0';
    int rc = fw_outline_parse(text, len, path, xy, count, err, errlen);
    free(text);
    return rc;
}
