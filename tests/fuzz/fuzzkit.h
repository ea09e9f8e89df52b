/*
 * What the libFuzzer targets in tests/fuzz/ share: a private scratch directory in
 * memory (/dev/shm, else $TMPDIR or /tmp), writing an input to a file there, and a
 * check that aborts (a crash libFuzzer reports) with a message.
 */
#ifndef WOUNDSCAN_FUZZKIT_H
#define WOUNDSCAN_FUZZKIT_H

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "pdecore/record.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* the scratch directory, made on first use and kept for the process */
__attribute__((unused)) static const char *fk_dir(void)
{
    static char dir[256];
    if (dir[0] == '\0') {
        const char *base = access("/dev/shm", W_OK | X_OK) == 0 ? "/dev/shm" : getenv("TMPDIR");
        snprintf(dir, sizeof dir, "%s/wsfuzz-XXXXXX", base != NULL ? base : "/tmp");
        if (mkdtemp(dir) == NULL) {
            perror("fuzz: mkdtemp");
            abort();
        }
    }
    return dir;
}

/* dir/name */
__attribute__((unused)) static const char *fk_path(const char *name)
{
    static char p[512];
    snprintf(p, sizeof p, "%s/%s", fk_dir(), name);
    return p;
}

/* Writes data to dir/name (replacing it); returns its path. */
__attribute__((unused)) static const char *fk_write(const char *name, const uint8_t *data, size_t size)
{
    const char *p = fk_path(name);
    FILE *f = fopen(p, "wb");
    if (f == NULL || (size > 0 && fwrite(data, 1, size, f) != size) || fclose(f) != 0) {
        perror(p);
        abort();
    }
    return p;
}

/* data as a NUL-terminated string of size bytes (malloc'ed) */
__attribute__((unused)) static char *fk_text(const uint8_t *data, size_t size)
{
    char *t = malloc(size + 1);
    if (t == NULL) {
        abort();
    }
    if (size > 0) {
        memcpy(t, data, size);
    }
    t[size] = '\0';
    return t;
}

__attribute__((unused, format(printf, 2, 3))) static void fk_check(int ok, const char *fmt, ...)
{
    if (!ok) {
        va_list ap;
        va_start(ap, fmt);
        fputs("fuzz check failed: ", stderr);
        vfprintf(stderr, fmt, ap);
        fputc('\n', stderr);
        va_end(ap);
        abort();
    }
}

/* An input read as a stream of bytes: past its end, zeros. */
typedef struct fk_stream {
    const uint8_t *p;
    size_t n;
} fk_stream;

__attribute__((unused)) static uint8_t fk_take(fk_stream *s)
{
    if (s->n == 0) {
        return 0;
    }
    s->n--;
    return *s->p++;
}

/* n (<= 8) bytes, little-endian */
__attribute__((unused)) static uint64_t fk_take_le(fk_stream *s, int n)
{
    uint64_t v = 0;
    for (int i = 0; i < n; i++) {
        v |= (uint64_t)fk_take(s) << (8 * i);
    }
    return v;
}

/* Rewrites a stored record's length fields and CRC (pdecore/record.h's layout: the
 * length at bytes 6..7, its complement at 8..9, the CRC-32 of the rest in the last 4),
 * so that a mutated record reaches the checks behind the CRC; records of 44 to 65535
 * bytes (others are left alone). */
__attribute__((unused)) static void fk_reseal_record(uint8_t *b, size_t n)
{
    if (n < 44 || n > 0xFFFFu) {
        return;
    }
    b[6] = (uint8_t)n;
    b[7] = (uint8_t)(n >> 8);
    b[8] = (uint8_t)~n;
    b[9] = (uint8_t)(~n >> 8);
    uint32_t crc = pde_record_crc32(0, b, n - 4);
    for (int k = 0; k < 4; k++) {
        b[n - 4 + (size_t)k] = (uint8_t)(crc >> (8 * k));
    }
}

/* The columns of the record store (fw/store.h) that fuzz_store overwrites, in the order
 * its inputs number them: first a visit's (every one but its id, patient and wound), then
 * its wound's (FK_STORE_VISIT_COLUMNS on). tests/fuzz/seeds.c writes a stored visit's
 * columns as such an input. */
#define FK_STORE_VISIT_COLUMNS 25
#define FK_STORE_COLUMNS 29
__attribute__((unused)) static const char *const fk_store_columns[FK_STORE_COLUMNS] = {
    "taken_at", "area_mm2", "volume_mm3", "max_depth_mm", "mean_depth_mm", "perimeter_mm",
    "length_mm", "width_mm", "area_sd", "volume_sd", "max_depth_sd", "perimeter_sd",
    "length_sd", "width_sd", "projected_area_mm2", "bed_area_mm2", "raised_volume_mm3",
    "margin_source", "valid_fraction", "valid_fraction_in_margin", "warnings", "record",
    "capture_path", "note", "calibration_id",
    /* the wound's */
    "site", "site_snomed", "aetiology", "first_seen",
};
/* an input's entry: column index, then the value's type and bytes */
enum { FK_NULL, FK_INT /* 8 bytes LE */, FK_REAL /* 8 bytes LE */, FK_TEXT /* 1-byte length */,
       FK_BLOB /* 2-byte length LE */ };

#endif
