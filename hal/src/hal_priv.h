/*
 * hal/'s private helpers, shared by netpbm.c, capture.c, replay.c and the projectors:
 * error messages, netpbm files opened for reading with a display name for messages, and
 * the projectors' shown_at.
 */
#ifndef WOUNDSCAN_HAL_PRIV_H
#define WOUNDSCAN_HAL_PRIV_H

#include <stdio.h>

#include "hal/capture.h"

#if defined(__GNUC__)
#define HAL_PRINTF(a, b) __attribute__((format(printf, a, b)))
#else
#define HAL_PRINTF(a, b)
#endif

/* Length of the valid UTF-8 sequence at s (n >= 1 bytes left), 0 when invalid (text.c). */
size_t hal_utf8_seq(const unsigned char *s, size_t n);

/* Writes a formatted message to err (when err != NULL and errlen > 0) and returns code. */
int hal_fail(char *err, size_t errlen, int code, const char *fmt, ...) HAL_PRINTF(4, 5);

/* A projector's shown_at from its table of times (-1: not shown): HAL_EINVAL for k
 * outside 0..count-1 or a NULL t_us, HAL_ESTATE when not shown. */
int hal_shown_at(const int64_t *shown, int count, int k, int64_t *t_us);

/* Opens a netpbm file for reading without blocking (a FIFO or device is refused),
 * reads its header into *info and checks that the raster is complete. On success *fp
 * is positioned at the raster (close it). Messages start with `name`. */
int hal_pnm_open(const char *path, const char *name, hal_pnm_info *info, FILE **fp,
                 char *err, size_t errlen);

/* Reads a P5 raster (info->width * info->height samples) into out, refusing samples
 * above maxval. */
int hal_pnm_read_gray(FILE *fp, const hal_pnm_info *info, const char *name, uint16_t *out,
                      char *err, size_t errlen);

/* Reads a Pf raster into out (top row first) in host order. */
int hal_pnm_read_pfm(FILE *fp, const hal_pnm_info *info, const char *name, float *out,
                     char *err, size_t errlen);

#endif
