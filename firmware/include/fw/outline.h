/*
 * An outline file (woundscan measure --outline FILE): a JSON array of at least 3 and at
 * most HAL_CAPTURE_MAX_POLYGON [x, y] points in image coordinates (pixels), the closing
 * point not repeated. The text is read strictly (hal/text.h: no NUL byte, no number
 * outside JSON's grammar, nothing after the array) and every coordinate must be finite.
 * Host (Linux) only; re-entrant.
 */
#ifndef WOUNDSCAN_FW_OUTLINE_H
#define WOUNDSCAN_FW_OUTLINE_H

#include <stddef.h>

/* Parses text[0..n) (text[n] must be '\0'); name starts the messages. Returns 0 with
 * *xy (x0, y0, x1, y1, ...; malloc'ed, free it) and *count points, or FW_EUSAGE (not
 * an outline), FW_EIO (unreadable) or FW_ENOMEM with a one-line reason in err (*xy NULL). */
int fw_outline_parse(const char *text, size_t n, const char *name, double **xy, int *count,
                     char *err, size_t errlen);

/* Reads and parses the file at path (at most 64 MiB); messages start with path. */
int fw_outline_read(const char *path, double **xy, int *count, char *err, size_t errlen);

#endif
