/*
 * PGM (P5), PPM (P6) and PFM ("Pf") reading and writing, our own (capture.h lists the
 * rules). Readers never trust a header: sizes are checked against the file's length
 * before anything is allocated, and a file that is not regular is refused.
 */
#include "hal/text.h"
#include "hal_priv.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define PNM_MAX_SIDE 65535
#define PNM_MAX_PIXELS (1u << 28)

int hal_fail(char *err, size_t errlen, int code, const char *fmt, ...)
{
    if (err != NULL && errlen > 0) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, errlen, fmt, ap);
        va_end(ap);
    }
    return code;
}

/* ---- header parsing ------------------------------------------------------------------- */

typedef struct pnm_reader {
    FILE *fp;
    size_t pos;   /* bytes consumed */
} pnm_reader;

static int rd_getc(pnm_reader *r)
{
    int c = getc(r->fp);
    if (c != EOF) {
        r->pos++;
    }
    return c;
}

static bool is_ws(int c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
}

/* The next byte of a P5/P6 header with a comment ('#' to the end of its line) read as
 * the line end that closes it, as libnetpbm does. */
static int rd_getc_nocomment(pnm_reader *r)
{
    int c = rd_getc(r);
    if (c == '#') {
        do {
            c = rd_getc(r);
        } while (c != EOF && c != '\n' && c != '\r');
    }
    return c;
}

/* Skips white space and comments, then reads a decimal number up to `max`; *after is
 * the byte that ended it (white space, a comment's line end, or EOF). */
static int rd_uint(pnm_reader *r, bool comments, long max, long *value, int *after)
{
    int c;
    do {
        c = comments ? rd_getc_nocomment(r) : rd_getc(r);
    } while (c != EOF && is_ws(c));
    if (c < '0' || c > '9') {
        return -1;
    }
    long v = 0;
    while (c >= '0' && c <= '9') {
        v = v * 10 + (c - '0');
        if (v > max) {
            return -2;
        }
        c = comments ? rd_getc_nocomment(r) : rd_getc(r);
    }
    *value = v;
    *after = c;
    return 0;
}

static int open_regular(const char *path, const char *name, FILE **fp, uint64_t *size,
                        char *err, size_t errlen)
{
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
    if (fd < 0) {
        int e = errno;
        return hal_fail(err, errlen, HAL_EIO, "%s: cannot open: %s", name, strerror(e));
    }
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        close(fd);
        return hal_fail(err, errlen, HAL_EFORMAT, "%s: not a regular file", name);
    }
    /* back to blocking reads (a regular file never blocks anyway) */
    int fl = fcntl(fd, F_GETFL);
    if (fl >= 0) {
        (void)fcntl(fd, F_SETFL, fl & ~O_NONBLOCK);
    }
    FILE *f = fdopen(fd, "rb");
    if (f == NULL) {
        close(fd);
        return hal_fail(err, errlen, HAL_ENOMEM, "%s: out of memory", name);
    }
    *fp = f;
    *size = (uint64_t)st.st_size;
    return 0;
}

static int parse_header(pnm_reader *r, const char *name, hal_pnm_info *info, char *err,
                        size_t errlen)
{
    int c0 = rd_getc(r), c1 = rd_getc(r);
    if (c0 != 'P' || (c1 != '5' && c1 != '6' && c1 != 'f')) {
        if (c0 == 'P' && c1 == 'F') {
            return hal_fail(err, errlen, HAL_EFORMAT,
                            "%s: a colour PFM (\"PF\"); only one channel (\"Pf\") is read", name);
        }
        return hal_fail(err, errlen, HAL_EFORMAT,
                        "%s: not a binary PGM, PPM or PFM (no P5, P6 or Pf magic number)", name);
    }
    info->type = (char)c1;
    bool pfm = c1 == 'f';
    int c = rd_getc(r);
    if (c == EOF || !(is_ws(c) || (!pfm && c == '#'))) {
        return hal_fail(err, errlen, HAL_EFORMAT, "%s: no white space after the magic number",
                        name);
    }
    if (!pfm && c == '#') {
        do {
            c = rd_getc(r);
        } while (c != EOF && c != '\n' && c != '\r');
    }
    static const char *const what[3] = {"width", "height", "maxval"};
    long v[3] = {0, 0, 0};
    int after = 0;
    for (int i = 0; i < (pfm ? 2 : 3); i++) {
        int e = rd_uint(r, !pfm, i < 2 ? PNM_MAX_SIDE : 65535, &v[i], &after);
        if (e == -2) {
            return hal_fail(err, errlen, HAL_EFORMAT, "%s: header %s is larger than %d", name,
                            what[i], i < 2 ? PNM_MAX_SIDE : 65535);
        }
        if (e != 0 || after == EOF || !is_ws(after)) {
            return hal_fail(err, errlen, HAL_EFORMAT, "%s: header %s is missing or malformed",
                            name, what[i]);
        }
        if (v[i] < 1) {
            return hal_fail(err, errlen, HAL_EFORMAT, "%s: header %s is 0", name, what[i]);
        }
    }
    info->width = (int)v[0];
    info->height = (int)v[1];
    info->maxval = pfm ? 0 : (int)v[2];
    info->scale = 0.0;
    if (pfm) {
        char tok[64];
        size_t n = 0;
        do {
            c = rd_getc(r);
        } while (c != EOF && is_ws(c));
        while (c != EOF && !is_ws(c) && n + 1 < sizeof tok) {
            tok[n++] = (char)c;
            c = rd_getc(r);
        }
        tok[n] = '\0';
        if (c == EOF || !is_ws(c)) {
            return hal_fail(err, errlen, HAL_EFORMAT, "%s: PFM scale is missing or malformed",
                            name);
        }
        double s = 0.0;
        if (n == 0 || hal_scan_number(tok, &s) != n || s == 0.0) {
            return hal_fail(err, errlen, HAL_EFORMAT,
                            "%s: PFM scale \"%s\" is not a finite non-zero number", name, tok);
        }
        info->scale = s;
    }
    if ((uint64_t)info->width * (uint64_t)info->height > PNM_MAX_PIXELS) {
        return hal_fail(err, errlen, HAL_EFORMAT, "%s: %dx%d is more than %u pixels", name,
                        info->width, info->height, PNM_MAX_PIXELS);
    }
    size_t px = (size_t)info->width * (size_t)info->height;
    size_t per = pfm ? 4u : (size_t)(info->maxval < 256 ? 1 : 2) * (info->type == '6' ? 3u : 1u);
    info->header_bytes = r->pos;
    info->raster_bytes = px * per;
    return 0;
}

int hal_pnm_open(const char *path, const char *name, hal_pnm_info *info, FILE **fp,
                 char *err, size_t errlen)
{
    uint64_t size = 0;
    FILE *f = NULL;
    int e = open_regular(path, name, &f, &size, err, errlen);
    if (e) {
        return e;
    }
    pnm_reader r = {f, 0};
    memset(info, 0, sizeof *info);
    e = parse_header(&r, name, info, err, errlen);
    if (e) {
        fclose(f);
        return e;
    }
    info->file_bytes = size;
    uint64_t have = size > info->header_bytes ? size - info->header_bytes : 0;
    if (have < info->raster_bytes) {
        fclose(f);
        return hal_fail(err, errlen, HAL_EFORMAT, "%s: truncated: %llu of %zu raster bytes",
                        name, (unsigned long long)have, info->raster_bytes);
    }
    *fp = f;
    return 0;
}

int hal_pnm_probe(const char *path, hal_pnm_info *info, char *err, size_t errlen)
{
    if (path == NULL || info == NULL) {
        return hal_fail(err, errlen, HAL_EINVAL, "hal_pnm_probe: NULL argument");
    }
    FILE *fp = NULL;
    int e = hal_pnm_open(path, path, info, &fp, err, errlen);
    if (e) {
        return e;
    }
    fclose(fp);
    return 0;
}

/* ---- rasters ------------------------------------------------------------------------ */

static int read_exact(FILE *fp, void *dst, size_t n, const char *name, char *err, size_t errlen)
{
    if (fread(dst, 1, n, fp) != n) {
        return hal_fail(err, errlen, ferror(fp) ? HAL_EIO : HAL_EFORMAT,
                        "%s: truncated while reading the raster", name);
    }
    return 0;
}

static bool host_little_endian(void)
{
    const uint16_t one = 1;
    uint8_t b;
    memcpy(&b, &one, 1);
    return b == 1;
}

/* The first sample of out[0, n) above maxval (its index), or n. */
static size_t first_above(const uint16_t *out, size_t n, unsigned maxval)
{
    for (size_t i = 0; i < n; i++) {
        if (out[i] > maxval) {
            return i;
        }
    }
    return n;
}

/* Reads `count` samples (1 or 2 bytes each, big-endian) into out, refusing > maxval.
 * Two-byte samples are read straight into out and swapped there, a chunk at a time
 * (no staging copy; the swap and the range check vectorise). */
static int read_samples(FILE *fp, int maxval, size_t count, int width, int channels,
                        const char *name, uint16_t *out, char *err, size_t errlen)
{
    size_t bps = maxval < 256 ? 1u : 2u;
    uint8_t chunk[8192];
    const size_t two_chunk = (size_t)1 << 16;
    size_t done = 0;
    while (done < count) {
        size_t n = count - done;
        size_t bad = n;
        if (bps == 2) {
            n = n > two_chunk ? two_chunk : n;
            int e = read_exact(fp, out + done, 2 * n, name, err, errlen);
            if (e) {
                return e;
            }
            uint16_t *o = out + done;
            unsigned top = 0;
            size_t i = 0;
            if (host_little_endian()) {
                /* four samples at a time in a 64-bit word: the bytes of each swapped,
                 * their bits or-ed (a maxval of 2^k - 1, a sensor's, is checked on the
                 * or; any other by first_above below) */
                const uint64_t lo = 0x00ff00ff00ff00ffull;
                uint64_t any = 0;
                for (; i + 4 <= n; i += 4) {
                    uint64_t x;
                    memcpy(&x, o + i, 8);
                    x = (x & lo) << 8 | (x >> 8 & lo);
                    memcpy(o + i, &x, 8);
                    any |= x;
                }
                any |= any >> 32;
                any |= any >> 16;
                top = (unsigned)(any & 0xffffu);
                for (; i < n; i++) {
                    o[i] = (uint16_t)(o[i] << 8 | o[i] >> 8);
                    top |= o[i];
                }
                if ((((unsigned)maxval + 1) & (unsigned)maxval) != 0) {
                    top = 65535; /* not 2^k - 1: look sample by sample */
                }
            } else {
                top = 65535;
            }
            if (top > (unsigned)maxval) {
                bad = first_above(o, n, (unsigned)maxval);
            }
        } else {
            n = n > sizeof chunk ? sizeof chunk : n;
            int e = read_exact(fp, chunk, n, name, err, errlen);
            if (e) {
                return e;
            }
            unsigned top = 0;
            for (size_t i = 0; i < n; i++) {
                out[done + i] = chunk[i];
                top = chunk[i] > top ? chunk[i] : top;
            }
            if (top > (unsigned)maxval) {
                bad = first_above(out + done, n, (unsigned)maxval);
            }
        }
        if (bad < n) {
            size_t p = (done + bad) / (size_t)channels;
            return hal_fail(err, errlen, HAL_EFORMAT,
                            "%s: sample %u at (%zu, %zu) exceeds maxval %d", name,
                            (unsigned)out[done + bad], p % (size_t)width, p / (size_t)width,
                            maxval);
        }
        done += n;
    }
    return 0;
}

int hal_pnm_read_gray(FILE *fp, const hal_pnm_info *info, const char *name, uint16_t *out,
                      char *err, size_t errlen)
{
    size_t count = (size_t)info->width * (size_t)info->height;
    return read_samples(fp, info->maxval, count, info->width, 1, name, out, err, errlen);
}

int hal_pnm_read_pfm(FILE *fp, const hal_pnm_info *info, const char *name, float *out,
                     char *err, size_t errlen)
{
    size_t w = (size_t)info->width;
    bool swap = (info->scale < 0) != host_little_endian();
    uint8_t *row = malloc(4 * w);
    if (row == NULL) {
        return hal_fail(err, errlen, HAL_ENOMEM, "%s: out of memory", name);
    }
    /* the file's first row is the image's bottom row */
    for (int j = info->height - 1; j >= 0; j--) {
        int e = read_exact(fp, row, 4 * w, name, err, errlen);
        if (e) {
            free(row);
            return e;
        }
        for (size_t i = 0; i < w; i++) {
            uint8_t *b = row + 4 * i;
            if (swap) {
                uint8_t t0 = b[0], t1 = b[1];
                b[0] = b[3];
                b[1] = b[2];
                b[2] = t1;
                b[3] = t0;
            }
            memcpy(&out[(size_t)j * w + i], b, 4);
        }
    }
    free(row);
    return 0;
}

/* ---- public readers ------------------------------------------------------------------- */

static int read_pnm(const char *path, char want, int *width, int *height, int *maxval,
                    uint16_t **pixels, char *err, size_t errlen)
{
    if (path == NULL || width == NULL || height == NULL || pixels == NULL) {
        return hal_fail(err, errlen, HAL_EINVAL, "netpbm reader: NULL argument");
    }
    hal_pnm_info info;
    FILE *fp = NULL;
    int e = hal_pnm_open(path, path, &info, &fp, err, errlen);
    if (e) {
        return e;
    }
    if (info.type != want) {
        fclose(fp);
        return hal_fail(err, errlen, HAL_EFORMAT, "%s: a %s file, expected %s", path,
                        info.type == '5' ? "P5" : info.type == '6' ? "P6" : "Pf",
                        want == '5' ? "a P5 PGM" : "a P6 PPM");
    }
    int ch = want == '6' ? 3 : 1;
    size_t count = (size_t)info.width * (size_t)info.height * (size_t)ch;
    uint16_t *buf = malloc(count * sizeof *buf);
    if (buf == NULL) {
        fclose(fp);
        return hal_fail(err, errlen, HAL_ENOMEM, "%s: out of memory", path);
    }
    e = read_samples(fp, info.maxval, count, info.width, ch, path, buf, err, errlen);
    fclose(fp);
    if (e) {
        free(buf);
        return e;
    }
    *width = info.width;
    *height = info.height;
    if (maxval != NULL) {
        *maxval = info.maxval;
    }
    *pixels = buf;
    return 0;
}

int hal_pgm_read(const char *path, int *width, int *height, int *maxval, uint16_t **pixels,
                 char *err, size_t errlen)
{
    return read_pnm(path, '5', width, height, maxval, pixels, err, errlen);
}

int hal_ppm_read(const char *path, int *width, int *height, int *maxval, uint16_t **rgb,
                 char *err, size_t errlen)
{
    return read_pnm(path, '6', width, height, maxval, rgb, err, errlen);
}

int hal_pfm_read(const char *path, int *width, int *height, float **values, char *err,
                 size_t errlen)
{
    if (path == NULL || width == NULL || height == NULL || values == NULL) {
        return hal_fail(err, errlen, HAL_EINVAL, "hal_pfm_read: NULL argument");
    }
    hal_pnm_info info;
    FILE *fp = NULL;
    int e = hal_pnm_open(path, path, &info, &fp, err, errlen);
    if (e) {
        return e;
    }
    if (info.type != 'f') {
        fclose(fp);
        return hal_fail(err, errlen, HAL_EFORMAT, "%s: a P%c file, expected a Pf PFM", path,
                        info.type);
    }
    float *buf = malloc((size_t)info.width * (size_t)info.height * sizeof *buf);
    if (buf == NULL) {
        fclose(fp);
        return hal_fail(err, errlen, HAL_ENOMEM, "%s: out of memory", path);
    }
    e = hal_pnm_read_pfm(fp, &info, path, buf, err, errlen);
    fclose(fp);
    if (e) {
        free(buf);
        return e;
    }
    *width = info.width;
    *height = info.height;
    *values = buf;
    return 0;
}

/* ---- writers ------------------------------------------------------------------------ */

static bool size_ok(int width, int height)
{
    return width >= 1 && width <= PNM_MAX_SIDE && height >= 1 && height <= PNM_MAX_SIDE &&
           (uint64_t)width * (uint64_t)height <= PNM_MAX_PIXELS;
}

/* Writes header and rows; row(j, buf) fills one row of rowbytes bytes. */
typedef void (*row_fn)(const void *src, int width, int j, uint8_t *out);

static int write_file(const char *path, const char *header, int width, int height,
                      size_t rowbytes, bool bottom_up, row_fn row, const void *src)
{
    uint8_t *buf = malloc(rowbytes);
    if (buf == NULL) {
        return HAL_ENOMEM;
    }
    FILE *fp = fopen(path, "wb");
    if (fp == NULL) {
        free(buf);
        return HAL_EIO;
    }
    bool ok = fputs(header, fp) >= 0;
    for (int k = 0; ok && k < height; k++) {
        int j = bottom_up ? height - 1 - k : k;
        row(src, width, j, buf);
        ok = fwrite(buf, 1, rowbytes, fp) == rowbytes;
    }
    free(buf);
    if (fclose(fp) != 0) {
        ok = false;
    }
    return ok ? 0 : HAL_EIO;
}

static void pgm_row8(const void *src, int width, int j, uint8_t *out)
{
    const uint16_t *p = (const uint16_t *)src + (size_t)j * (size_t)width;
    for (int i = 0; i < width; i++) {
        out[i] = (uint8_t)p[i];
    }
}

static void pgm_row16(const void *src, int width, int j, uint8_t *out)
{
    const uint16_t *p = (const uint16_t *)src + (size_t)j * (size_t)width;
    for (int i = 0; i < width; i++) {
        out[2 * i] = (uint8_t)(p[i] >> 8);
        out[2 * i + 1] = (uint8_t)(p[i] & 0xffu);
    }
}

int hal_pgm_write(const char *path, int width, int height, int maxval, const uint16_t *pixels)
{
    if (path == NULL || pixels == NULL || !size_ok(width, height) || maxval < 1 ||
        maxval > 65535) {
        return HAL_EINVAL;
    }
    size_t n = (size_t)width * (size_t)height;
    for (size_t i = 0; i < n; i++) {
        if (pixels[i] > maxval) {
            return HAL_EINVAL;
        }
    }
    char header[64];
    snprintf(header, sizeof header, "P5\n%d %d\n%d\n", width, height, maxval);
    bool wide = maxval >= 256;
    return write_file(path, header, width, height, (size_t)width * (wide ? 2u : 1u), false,
                      wide ? pgm_row16 : pgm_row8, pixels);
}

static void ppm_row(const void *src, int width, int j, uint8_t *out)
{
    memcpy(out, (const uint8_t *)src + (size_t)j * 3u * (size_t)width, 3u * (size_t)width);
}

int hal_ppm_write(const char *path, int width, int height, const uint8_t *rgb)
{
    if (path == NULL || rgb == NULL || !size_ok(width, height)) {
        return HAL_EINVAL;
    }
    char header[64];
    snprintf(header, sizeof header, "P6\n%d %d\n255\n", width, height);
    return write_file(path, header, width, height, 3u * (size_t)width, false, ppm_row, rgb);
}

/* f's bits at out, little-endian */
static inline void put_float_le(uint8_t *out, float f)
{
    uint32_t u;
    memcpy(&u, &f, 4);
    out[0] = (uint8_t)(u & 0xffu);
    out[1] = (uint8_t)((u >> 8) & 0xffu);
    out[2] = (uint8_t)((u >> 16) & 0xffu);
    out[3] = (uint8_t)(u >> 24);
}

static void pfm_row_le(const void *src, int width, int j, uint8_t *out)
{
    const float *p = (const float *)src + (size_t)j * (size_t)width;
    for (int i = 0; i < width; i++) {
        put_float_le(out + 4 * i, p[i]);
    }
}

/* a row of doubles as little-endian floats; NaN and infinities as NaN */
static void pfm_row_double(const void *src, int width, int j, uint8_t *out)
{
    const double *p = (const double *)src + (size_t)j * (size_t)width;
    for (int i = 0; i < width; i++) {
        put_float_le(out + 4 * i, isfinite(p[i]) ? (float)p[i] : NAN);
    }
}

static int pfm_write(const char *path, int width, int height, row_fn row, const void *values)
{
    if (path == NULL || values == NULL || !size_ok(width, height)) {
        return HAL_EINVAL;
    }
    char header[64];
    snprintf(header, sizeof header, "Pf\n%d %d\n-1.0\n", width, height);
    return write_file(path, header, width, height, 4u * (size_t)width, true, row, values);
}

int hal_pfm_write_double(const char *path, int width, int height, const double *values)
{
    return pfm_write(path, width, height, pfm_row_double, values);
}

int hal_pfm_write(const char *path, int width, int height, const float *values)
{
    return pfm_write(path, width, height, pfm_row_le, values);
}
