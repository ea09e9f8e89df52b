/*
 * Strict text input for every hosted reader: numbers in options and file headers, and
 * JSON documents (the capture manifest, scene files, outlines).
 *
 * A number is decimal and finite, the whole string and nothing else:
 *   [+-] digits [. digits] [(e|E) [+-] digits], or [+-] . digits [exponent]
 * No white space before or after, no hexadecimal, no "nan" or "inf", no value that
 * overflows a double (1e999); an underflow to 0 or to a subnormal is accepted. An
 * integer is [+-] digits within the type's range ("1.0" and "1e3" are not integers).
 *
 * A JSON document (RFC 8259) is refused with a one-line reason that starts with the
 * document's name and gives its line: a NUL byte, invalid UTF-8, a "\u0000" escape
 * (cJSON would cut the string there), a number outside RFC 8259's grammar ("01", "+1",
 * ".5", "1.", "NaN", "Infinity"), text after the value, or JSON that does not parse. A
 * number too large for a double (1e999) is grammatical JSON: cJSON gives it as +-inf,
 * and each reader refuses it with the key it is at (hal_json_finite helps). Host (Linux) only; every function is re-entrant and keeps no state.
 */
#ifndef WOUNDSCAN_HAL_TEXT_H
#define WOUNDSCAN_HAL_TEXT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include <cjson/cJSON.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The number that starts s, read strictly (above): returns the bytes it takes (0 when s
 * does not start with one, or when it is not finite) and its value in *out. What follows
 * is the caller's business ("1.5/2" reads 3 bytes). */
size_t hal_scan_number(const char *s, double *out);

/* s is exactly one number within [lo, hi]: true and *out, else false (*out unchanged). */
bool hal_parse_number(const char *s, double lo, double hi, double *out);

/* s is exactly one decimal integer within [lo, hi]. */
bool hal_parse_int(const char *s, long long lo, long long hi, long long *out);

/* s is exactly one unsigned decimal integer (no sign) within [0, hi]. */
bool hal_parse_u64(const char *s, uint64_t hi, uint64_t *out);

/* Parses the JSON document text[0..n) (text[n] must be '\0') strictly (above). Returns 0
 * and *root (cJSON_Delete it), or HAL_EFORMAT with "NAME: line L[, column C]: why" in
 * err (err may be NULL), or HAL_ENOMEM / HAL_EINVAL. A leading UTF-8 byte order mark
 * is skipped, as RFC 8259 allows. */
int hal_json_parse(const char *text, size_t n, const char *name, cJSON **root, char *err,
                   size_t errlen);

/* v is a cJSON number and finite. */
bool hal_json_finite(const cJSON *v);

#ifdef __cplusplus
}
#endif

#endif /* WOUNDSCAN_HAL_TEXT_H */
