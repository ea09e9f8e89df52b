/* PGM, PPM and PFM: exact round trips, headers as other writers make them (comments,
 * odd white space), both PFM byte orders and its bottom-to-top rows, and refusals of
 * broken files. Files are built byte by byte here, from the format definitions. */
#include "testkit.h"
#include "capfix.h"

#include <fcntl.h>

static char *tmpdir;

static int setup(void **state)
{
    tmpdir = fx_mkdtemp();
    return tmpdir == NULL;
}

static int teardown(void **state)
{
    fx_rmtree(tmpdir);
    free(tmpdir);
    return 0;
}

static const char *tpath(const char *name)
{
    static char p[4400];
    snprintf(p, sizeof p, "%s/%s", tmpdir, name);
    return p;
}

/* header text followed by raw bytes */
static void write_file(const char *name, const char *header, const uint8_t *data, size_t n)
{
    FILE *f = fopen(tpath(name), "wb");
    assert_non_null(f);
    fwrite(header, 1, strlen(header), f);
    if (n) fwrite(data, 1, n, f);
    fclose(f);
}

static void expect_error(int rc, const char *err, int want, const char *needle)
{
    if (rc != want || strstr(err, needle) == NULL) {
        fail_msg("expected status %d with \"%s\", got %d: \"%s\"", want, needle, rc, err);
    }
}

static void test_pgm_8_and_16_bit_round_trip_exactly(void **state)
{
    const int maxvals[5] = {1, 200, 255, 1023, 65535};
    for (int m = 0; m < 5; m++) {
        int w = 37, h = 11, maxval = maxvals[m];
        uint16_t *px = malloc((size_t)(w * h) * sizeof *px);
        uint32_t s = (uint32_t)maxval;
        for (int i = 0; i < w * h; i++) px[i] = (uint16_t)(fx_next(&s) % (uint32_t)(maxval + 1));
        px[0] = (uint16_t)maxval;
        assert_ok(hal_pgm_write(tpath("a.pgm"), w, h, maxval, px));
        int rw, rh, rm;
        uint16_t *got = NULL;
        char err[256] = "";
        assert_ok(hal_pgm_read(tpath("a.pgm"), &rw, &rh, &rm, &got, err, sizeof err));
        assert_int_equal(rw, w);
        assert_int_equal(rh, h);
        assert_int_equal(rm, maxval);
        assert_memory_equal(px, got, (size_t)(w * h) * sizeof *px);
        /* the file is exactly header + samples, 1 or 2 bytes each */
        struct stat st;
        assert_int_equal(stat(tpath("a.pgm"), &st), 0);
        char header[64];
        int hl = snprintf(header, sizeof header, "P5\n%d %d\n%d\n", w, h, maxval);
        assert_int_equal((long)st.st_size, hl + w * h * (maxval < 256 ? 1 : 2));
        free(got);
        free(px);
    }
}

static void test_pgm_16_bit_samples_are_most_significant_byte_first(void **state)
{
    const uint8_t raw[6] = {0x01, 0x02, 0xff, 0x00, 0x00, 0xfe};
    write_file("be.pgm", "P5 3 1 65535\n", raw, sizeof raw);
    int w, h, m;
    uint16_t *px = NULL;
    char err[256];
    assert_ok(hal_pgm_read(tpath("be.pgm"), &w, &h, &m, &px, err, sizeof err));
    assert_int_equal(px[0], 0x0102);
    assert_int_equal(px[1], 0xff00);
    assert_int_equal(px[2], 0x00fe);
    free(px);
    uint16_t v[2] = {0x1234, 0x00ab};
    assert_ok(hal_pgm_write(tpath("w.pgm"), 2, 1, 65535, v));
    size_t n;
    char *t = fx_read_text(tpath("w.pgm"), &n);
    assert_int_equal(n, strlen("P5\n2 1\n65535\n") + 4);
    const uint8_t want[4] = {0x12, 0x34, 0x00, 0xab};
    assert_memory_equal(t + n - 4, want, 4);
    free(t);
}

/* Headers as Netpbm allows them: comments anywhere before the raster, any white space,
 * a comment closing the maxval (libnetpbm reads it as the line end). */
static void test_pgm_headers_with_comments_and_odd_white_space_are_read(void **state)
{
    const char *headers[] = {
        "P5\n# made by another program\n4 3\n# the maxval:\n200\n",
        "P5 4 3 200\n",
        "P5\t4\r\n3\v\f200\r",
        "P5#c\n4#width\n#x\n3 # height\n200#maxval\n",
        "P5\n0004 003\n00200\n",
    };
    uint8_t raw[12];
    for (int i = 0; i < 12; i++) raw[i] = (uint8_t)(i * 17);
    for (size_t k = 0; k < sizeof headers / sizeof headers[0]; k++) {
        write_file("c.pgm", headers[k], raw, sizeof raw);
        int w = 0, h = 0, m = 0;
        uint16_t *px = NULL;
        char err[256] = "";
        int rc = hal_pgm_read(tpath("c.pgm"), &w, &h, &m, &px, err, sizeof err);
        if (rc != 0) fail_msg("header %zu: expected success, got %d: %s", k, rc, err);
        assert_int_equal(w, 4);
        assert_int_equal(h, 3);
        assert_int_equal(m, 200);
        for (int i = 0; i < 12; i++) assert_int_equal(px[i], raw[i]);
        free(px);
    }
    /* bytes after the raster (another image, per Netpbm) are ignored */
    uint8_t more[20] = {0};
    memcpy(more, raw, 12);
    write_file("c.pgm", "P5 4 3 255\n", more, sizeof more);
    int w, h, m;
    uint16_t *px = NULL;
    char err[256];
    assert_ok(hal_pgm_read(tpath("c.pgm"), &w, &h, &m, &px, err, sizeof err));
    free(px);
}

static void test_broken_pgm_files_are_refused_with_the_reason(void **state)
{
    struct { const char *header; size_t bytes; const char *needle; } cases[] = {
        {"P5\n4 3\n255\n", 11, "truncated: 11 of 12"},
        {"P5\n4 3\n1000\n", 23, "truncated: 23 of 24"},
        {"P5\n4 3\n", 0, "maxval is missing"},
        {"P5\n4 3 255", 0, "maxval is missing"},
        {"P5\n4", 0, "width is missing"},
        {"P5\n4 ", 0, "height is missing"},
        {"P5\n0 3\n255\n", 0, "width is 0"},
        {"P5\n4 3\n0\n", 0, "maxval is 0"},
        {"P5\n4 3\n65536\n", 0, "maxval is larger than 65535"},
        {"P5\n65536 1\n255\n", 0, "width is larger than 65535"},
        {"P5\n60000 60000\n255\n", 0, "more than 268435456 pixels"},
        {"P5\n-4 3\n255\n", 0, "width is missing or malformed"},
        {"P5\n4x 3\n255\n", 0, "width is missing or malformed"},
        {"P54 3\n255\n", 0, "no white space after the magic number"},
        {"P2\n4 3\n255\n", 0, "not a binary PGM"},
        {"", 0, "not a binary PGM"},
        {"P6\n4 3\n255\n", 36, "a P6 file, expected a P5 PGM"},
    };
    uint8_t zero[64] = {0};
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        write_file("b.pgm", cases[k].header, zero, cases[k].bytes);
        int w, h, m;
        uint16_t *px = NULL;
        char err[256] = "";
        int rc = hal_pgm_read(tpath("b.pgm"), &w, &h, &m, &px, err, sizeof err);
        expect_error(rc, err, HAL_EFORMAT, cases[k].needle);
        assert_non_null(strstr(err, "b.pgm")); /* the message names the file */
        assert_null(px);
    }
    uint8_t big[2] = {0x04, 0x00}; /* 1024 > maxval 1023 */
    write_file("b.pgm", "P5 1 1 1023\n", big, 2);
    int w, h, m;
    uint16_t *px = NULL;
    char err[256] = "";
    expect_error(hal_pgm_read(tpath("b.pgm"), &w, &h, &m, &px, err, sizeof err), err, HAL_EFORMAT,
                 "sample 1024 at (0, 0) exceeds maxval 1023");
    expect_error(hal_pgm_read(tpath("none.pgm"), &w, &h, &m, &px, err, sizeof err), err, HAL_EIO,
                 "cannot open");
    assert_int_equal(mkfifo(tpath("fifo.pgm"), 0600), 0);
    expect_error(hal_pgm_read(tpath("fifo.pgm"), &w, &h, &m, &px, err, sizeof err), err,
                 HAL_EFORMAT, "not a regular file");
}

/* A sample over maxval anywhere in a large 16-bit raster (past the reader's first
 * chunk, in a group of four or in the tail of a row count not divisible by four), for
 * a sensor's maxval 2^k - 1 and for any other: refused, naming the first such sample. */
static void test_pgm_16_bit_sample_over_maxval_is_found_anywhere(void **state)
{
    const int w = 301, h = 257; /* 77357 samples: two chunks, a tail of 1 */
    const struct { int maxval, x, y; } cases[] = {
        {1023, 0, 0}, {1023, 300, 256}, {1023, 123, 230}, {1000, 7, 250}, {1000, 300, 256},
    };
    uint8_t *raw = malloc((size_t)w * h * 2);
    assert_non_null(raw);
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        int maxval = cases[c].maxval;
        uint32_t s = 7u + (uint32_t)c;
        for (int i = 0; i < w * h; i++) {
            unsigned v = fx_next(&s) % (unsigned)(maxval + 1);
            raw[2 * i] = (uint8_t)(v >> 8);
            raw[2 * i + 1] = (uint8_t)(v & 0xffu);
        }
        int bad = cases[c].y * w + cases[c].x;
        unsigned over = (unsigned)maxval + 1u + (unsigned)c;
        raw[2 * bad] = (uint8_t)(over >> 8);
        raw[2 * bad + 1] = (uint8_t)(over & 0xffu);
        if (bad + 5 < w * h) { /* a later one is not the one reported */
            raw[2 * (bad + 5)] = 0xff;
            raw[2 * (bad + 5) + 1] = 0xff;
        }
        char header[64], want[96];
        snprintf(header, sizeof header, "P5\n%d %d\n%d\n", w, h, maxval);
        write_file("big.pgm", header, raw, (size_t)w * h * 2);
        snprintf(want, sizeof want, "sample %u at (%d, %d) exceeds maxval %d", over, cases[c].x,
                 cases[c].y, maxval);
        int rw, rh, rm;
        uint16_t *px = NULL;
        char err[256] = "";
        expect_error(hal_pgm_read(tpath("big.pgm"), &rw, &rh, &rm, &px, err, sizeof err), err,
                     HAL_EFORMAT, want);
        assert_null(px);
    }
    free(raw);
}

static void test_pgm_writer_refuses_bad_arguments(void **state)
{
    uint16_t px[4] = {0, 1, 2, 300};
    assert_int_equal(hal_pgm_write(tpath("x.pgm"), 4, 1, 255, px), HAL_EINVAL); /* 300 > 255 */
    assert_int_equal(hal_pgm_write(tpath("x.pgm"), 0, 1, 255, px), HAL_EINVAL);
    assert_int_equal(hal_pgm_write(tpath("x.pgm"), 4, 1, 0, px), HAL_EINVAL);
    assert_int_equal(hal_pgm_write(tpath("x.pgm"), 4, 1, 65536, px), HAL_EINVAL);
    assert_int_equal(hal_pgm_write(tpath("x.pgm"), 4, 1, 1023, NULL), HAL_EINVAL);
    assert_int_equal(hal_pgm_write(tpath("nodir/x.pgm"), 4, 1, 1023, px), HAL_EIO);
}

static void test_ppm_round_trips_and_probe_reads_headers(void **state)
{
    uint8_t rgb[3 * 5 * 4];
    uint32_t s = 5;
    for (size_t i = 0; i < sizeof rgb; i++) rgb[i] = (uint8_t)fx_next(&s);
    assert_ok(hal_ppm_write(tpath("p.ppm"), 5, 4, rgb));
    int w, h, m;
    uint16_t *got = NULL;
    char err[256];
    assert_ok(hal_ppm_read(tpath("p.ppm"), &w, &h, &m, &got, err, sizeof err));
    assert_int_equal(w, 5);
    assert_int_equal(h, 4);
    assert_int_equal(m, 255);
    for (size_t i = 0; i < sizeof rgb; i++) assert_int_equal(got[i], rgb[i]);
    free(got);
    hal_pnm_info info;
    assert_ok(hal_pnm_probe(tpath("p.ppm"), &info, err, sizeof err));
    assert_int_equal(info.type, '6');
    assert_int_equal(info.header_bytes, strlen("P6\n5 4\n255\n"));
    assert_int_equal(info.raster_bytes, sizeof rgb);
    assert_int_equal(info.file_bytes, info.header_bytes + sizeof rgb);
}

/* PFM as defined: "Pf", rows bottom to top, a negative scale for little-endian. */
static void test_pfm_writes_bottom_up_little_endian_and_round_trips(void **state)
{
    int w = 3, h = 2;
    float v[6] = {1.5f, -2.25f, NAN, INFINITY, 1e-40f, 150.125f};
    assert_ok(hal_pfm_write(tpath("d.pfm"), w, h, v));
    size_t n;
    char *t = fx_read_text(tpath("d.pfm"), &n);
    const char *hdr = "Pf\n3 2\n-1.0\n";
    assert_int_equal(n, strlen(hdr) + 24);
    assert_memory_equal(t, hdr, strlen(hdr));
    /* first stored row = the image's bottom row (v[3..5]), little-endian */
    const uint8_t *raw = (const uint8_t *)t + strlen(hdr);
    for (int i = 0; i < 3; i++) {
        uint32_t bits;
        memcpy(&bits, &v[3 + i], 4);
        for (int b = 0; b < 4; b++) {
            assert_int_equal(raw[4 * i + b], (bits >> (8 * b)) & 0xffu);
        }
    }
    free(t);
    int rw, rh;
    float *got = NULL;
    char err[256];
    assert_ok(hal_pfm_read(tpath("d.pfm"), &rw, &rh, &got, err, sizeof err));
    assert_int_equal(rw, w);
    assert_int_equal(rh, h);
    assert_memory_equal(got, v, sizeof v);
    free(got);
}

/* From doubles: each rounded to float, non-finite values as NaN, the same file as
 * hal_pfm_write of those floats (fw_write_scan_pfm writes a scan's Z with it). */
static void test_pfm_from_doubles_is_the_pfm_of_their_floats(void **state)
{
    enum { w = 4, h = 3 };
    const double d[w * h] = {1.5, -2.25, NAN, INFINITY, -INFINITY, 1e-300, 150.1234567891,
                             1e39, -0.0, 0.1, 123456.789, -7.75};
    float f[w * h];
    for (int i = 0; i < w * h; i++) {
        f[i] = isfinite(d[i]) ? (float)d[i] : NAN;
    }
    assert_ok(hal_pfm_write_double(tpath("dd.pfm"), w, h, d));
    assert_ok(hal_pfm_write(tpath("df.pfm"), w, h, f));
    size_t na, nb;
    char *a = fx_read_text(tpath("dd.pfm"), &na), *b = fx_read_text(tpath("df.pfm"), &nb);
    assert_int_equal(na, nb);
    assert_memory_equal(a, b, na);
    free(a);
    free(b);
    int rw, rh;
    float *got = NULL;
    char err[256];
    assert_ok(hal_pfm_read(tpath("dd.pfm"), &rw, &rh, &got, err, sizeof err));
    assert_true(isnan(got[2]) && isnan(got[3]) && isnan(got[4]));
    assert_true(isinf(got[7])); /* finite in double, beyond float */
    assert_true(got[6] == (float)150.1234567891);
    free(got);
    assert_int_equal(hal_pfm_write_double(tpath("dd.pfm"), 0, h, d), HAL_EINVAL);
    assert_int_equal(hal_pfm_write_double(tpath("dd.pfm"), w, h, NULL), HAL_EINVAL);
}

static void test_pfm_big_endian_files_are_read(void **state)
{
    float v[4] = {3.0f, -0.5f, 1234.5678f, NAN};
    uint8_t raw[16];
    /* rows bottom to top: the file holds v[2], v[3], then v[0], v[1] */
    const int order[4] = {2, 3, 0, 1};
    for (int i = 0; i < 4; i++) {
        uint32_t bits;
        memcpy(&bits, &v[order[i]], 4);
        for (int b = 0; b < 4; b++) raw[4 * i + b] = (uint8_t)(bits >> (24 - 8 * b));
    }
    write_file("be.pfm", "Pf\n2 2\n1.0\n", raw, sizeof raw);
    int w, h;
    float *got = NULL;
    char err[256] = "";
    assert_ok(hal_pfm_read(tpath("be.pfm"), &w, &h, &got, err, sizeof err));
    assert_memory_equal(got, v, sizeof v);
    free(got);
    write_file("be.pfm", "Pf 2 2 4.5\n", raw, sizeof raw); /* any positive scale, one line */
    assert_ok(hal_pfm_read(tpath("be.pfm"), &w, &h, &got, err, sizeof err));
    assert_memory_equal(got, v, sizeof v);
    free(got);
}

static void test_broken_pfm_files_are_refused(void **state)
{
    uint8_t zero[64] = {0};
    struct { const char *header; size_t bytes; const char *needle; } cases[] = {
        {"Pf\n2 2\n0\n", 16, "not a finite non-zero number"},
        {"Pf\n2 2\nabc\n", 16, "not a finite non-zero number"},
        {"Pf\n2 2\n-1.0x\n", 16, "not a finite non-zero number"},
        {"Pf\n2 2\n-1.0\n", 15, "truncated: 15 of 16"},
        {"Pf\n2 2\n", 0, "scale is missing"},
        {"PF\n2 2\n-1.0\n", 48, "colour PFM"},
        {"Pf\n2 # c\n2\n-1\n", 16, "height is missing or malformed"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        write_file("b.pfm", cases[k].header, zero, cases[k].bytes);
        int w, h;
        float *got = NULL;
        char err[256] = "";
        expect_error(hal_pfm_read(tpath("b.pfm"), &w, &h, &got, err, sizeof err), err, HAL_EFORMAT,
                     cases[k].needle);
        assert_null(got);
    }
    write_file("b.pgm", "P5 2 2 255\n", zero, 4);
    int w, h;
    float *got = NULL;
    char err[256] = "";
    expect_error(hal_pfm_read(tpath("b.pgm"), &w, &h, &got, err, sizeof err), err, HAL_EFORMAT,
                 "expected a Pf PFM");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pgm_8_and_16_bit_round_trip_exactly),
        cmocka_unit_test(test_pgm_16_bit_samples_are_most_significant_byte_first),
        cmocka_unit_test(test_pgm_headers_with_comments_and_odd_white_space_are_read),
        cmocka_unit_test(test_broken_pgm_files_are_refused_with_the_reason),
        cmocka_unit_test(test_pgm_16_bit_sample_over_maxval_is_found_anywhere),
        cmocka_unit_test(test_pgm_writer_refuses_bad_arguments),
        cmocka_unit_test(test_ppm_round_trips_and_probe_reads_headers),
        cmocka_unit_test(test_pfm_writes_bottom_up_little_endian_and_round_trips),
        cmocka_unit_test(test_pfm_from_doubles_is_the_pfm_of_their_floats),
        cmocka_unit_test(test_pfm_big_endian_files_are_read),
        cmocka_unit_test(test_broken_pfm_files_are_refused),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
