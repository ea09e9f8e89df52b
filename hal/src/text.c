/*
 * Strict numbers and JSON text (hal/text.h).
 */
#include "hal/text.h"
#include "hal/hal.h"
#include "hal_priv.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static bool is_digit(char c)
{
    return c >= '0' && c <= '9';
}

static size_t digits(const char *s)
{
    size_t n = 0;
    while (is_digit(s[n])) {
        n++;
    }
    return n;
}

/* the length of the decimal number's text at s (0: none); json: RFC 8259's grammar */
static size_t number_len(const char *s, bool json)
{
    size_t i = 0;
    if (s[i] == '-' || (!json && s[i] == '+')) {
        i++;
    }
    size_t whole = digits(s + i);
    if (json && (whole == 0 || (whole > 1 && s[i] == '0'))) {
        return 0;
    }
    i += whole;
    size_t frac = 0;
    if (s[i] == '.') {
        frac = digits(s + i + 1);
        if (frac == 0) {
            return 0; /* "1." is not a number: the point needs digits after it */
        }
        i += 1 + frac;
    }
    if (whole == 0 && frac == 0) {
        return 0;
    }
    if (s[i] == 'e' || s[i] == 'E') {
        size_t j = i + 1;
        if (s[j] == '+' || s[j] == '-') {
            j++;
        }
        size_t ex = digits(s + j);
        if (ex == 0) {
            return 0;
        }
        i = j + ex;
    }
    return i;
}

/* the value of the n-byte number text at s, false when not finite */
static bool number_value(const char *s, size_t n, double *out)
{
    char small[128];
    char *tok = n < sizeof small ? small : malloc(n + 1);
    if (n == 0 || tok == NULL) {
        return false;
    }
    memcpy(tok, s, n);
    tok[n] = '\0';
    char *end = NULL;
    double v = strtod(tok, &end);
    bool ok = end == tok + n && isfinite(v);
    if (tok != small) {
        free(tok);
    }
    if (ok) {
        *out = v;
    }
    return ok;
}

size_t hal_scan_number(const char *s, double *out)
{
    if (s == NULL || out == NULL) {
        return 0;
    }
    size_t n = number_len(s, false);
    double v;
    if (n == 0 || !number_value(s, n, &v)) {
        return 0;
    }
    *out = v;
    return n;
}

bool hal_parse_number(const char *s, double lo, double hi, double *out)
{
    double v;
    size_t n = hal_scan_number(s, &v);
    if (n == 0 || s[n] != '\0' || !(v >= lo && v <= hi)) {
        return false;
    }
    *out = v;
    return true;
}

bool hal_parse_int(const char *s, long long lo, long long hi, long long *out)
{
    if (s == NULL || out == NULL) {
        return false;
    }
    size_t i = (s[0] == '+' || s[0] == '-') ? 1u : 0u;
    size_t d = digits(s + i);
    if (d == 0 || s[i + d] != '\0') {
        return false;
    }
    errno = 0;
    char *end = NULL;
    long long v = strtoll(s, &end, 10);
    if (errno != 0 || *end != '\0' || v < lo || v > hi) {
        return false;
    }
    *out = v;
    return true;
}

bool hal_parse_u64(const char *s, uint64_t hi, uint64_t *out)
{
    if (s == NULL || out == NULL) {
        return false;
    }
    size_t d = digits(s);
    if (d == 0 || s[d] != '\0') {
        return false;
    }
    errno = 0;
    char *end = NULL;
    unsigned long long v = strtoull(s, &end, 10);
    if (errno != 0 || *end != '\0' || v > hi) {
        return false;
    }
    *out = (uint64_t)v;
    return true;
}

/* ---- JSON ------------------------------------------------------------------------------- */

size_t hal_utf8_seq(const unsigned char *s, size_t n)
{
    unsigned c = s[0];
    if (c < 0x80) {
        return 1;
    }
    size_t len;
    unsigned cp, min;
    if (c >= 0xc2 && c <= 0xdf) {
        len = 2;
        cp = c & 0x1f;
        min = 0x80;
    } else if (c >= 0xe0 && c <= 0xef) {
        len = 3;
        cp = c & 0x0f;
        min = 0x800;
    } else if (c >= 0xf0 && c <= 0xf4) {
        len = 4;
        cp = c & 0x07;
        min = 0x10000;
    } else {
        return 0;
    }
    if (n < len) {
        return 0;
    }
    for (size_t i = 1; i < len; i++) {
        if ((s[i] & 0xc0) != 0x80) {
            return 0;
        }
        cp = cp << 6 | (s[i] & 0x3fu);
    }
    if (cp < min || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff)) {
        return 0;
    }
    return len;
}

static bool number_char(char c)
{
    return is_digit(c) || c == '-' || c == '+' || c == '.' || c == 'e' || c == 'E';
}

/* The raw text's checks, before cJSON sees it: NUL, UTF-8, \u0000, numbers. */
static int check_json_text(const char *text, size_t n, const char *name, char *err, size_t errlen)
{
    const unsigned char *u = (const unsigned char *)text;
    size_t line = 1, col = 1;
    bool in_string = false;
    for (size_t i = 0; i < n;) {
        if (u[i] == 0) {
            return hal_fail(err, errlen, HAL_EFORMAT, "%s: line %zu: a NUL byte (not JSON text)",
                            name, line);
        }
        size_t l = hal_utf8_seq(u + i, n - i);
        if (l == 0) {
            return hal_fail(err, errlen, HAL_EFORMAT, "%s: line %zu: byte %zu is not valid UTF-8",
                            name, line, i);
        }
        if (in_string && u[i] == '\\' && i + 1 < n) {
            if (u[i + 1] == 'u' && i + 5 < n && memcmp(text + i + 2, "0000", 4) == 0) {
                return hal_fail(err, errlen, HAL_EFORMAT, "%s: line %zu: a string holds \\u0000",
                                name, line);
            }
            i += 2;
            col += 2;
            continue;
        }
        if (u[i] == '"') {
            in_string = !in_string;
        } else if (!in_string && number_char(text[i]) && text[i] != 'e' && text[i] != 'E') {
            size_t run = 1;
            while (i + run < n && number_char(text[i + run])) {
                run++;
            }
            if (number_len(text + i, true) != run) {
                return hal_fail(err, errlen, HAL_EFORMAT,
                                "%s: line %zu, column %zu: '%.*s' is not a JSON number", name, line,
                                col, (int)(run > 40 ? 40 : run), text + i);
            }
            i += run;
            col += run;
            continue;
        }
        if (u[i] == '\n') {
            line++;
            col = 1;
        } else {
            col++;
        }
        i += l;
    }
    return 0;
}

int hal_json_parse(const char *text, size_t n, const char *name, cJSON **root, char *err,
                   size_t errlen)
{
    if (text == NULL || root == NULL || name == NULL || text[n] != '\0') {
        return hal_fail(err, errlen, HAL_EINVAL, "hal_json_parse: bad argument");
    }
    int e = check_json_text(text, n, name, err, errlen);
    if (e) {
        return e;
    }
    const char *start = text;
    if (n >= 3 && memcmp(text, "\xef\xbb\xbf", 3) == 0) {
        start += 3; /* a byte order mark, which RFC 8259 lets a parser ignore */
    }
    const char *end = NULL;
    cJSON *tree = cJSON_ParseWithOpts(start, &end, 1);
    if (tree == NULL) {
        size_t line = 1, col = 1;
        const char *stop = (end != NULL && end >= text && end <= text + n) ? end : text;
        for (const char *p = text; p < stop; p++) {
            if (*p == '\n') {
                line++;
                col = 1;
            } else {
                col++;
            }
        }
        return hal_fail(err, errlen, HAL_EFORMAT, "%s: line %zu, column %zu: not valid JSON", name,
                        line, col);
    }
    *root = tree;
    return 0;
}

bool hal_json_finite(const cJSON *v)
{
    return cJSON_IsNumber(v) && isfinite(v->valuedouble);
}
