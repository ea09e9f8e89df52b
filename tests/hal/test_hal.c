/* The HAL's shared pieces: pixel access for every frame format (the packed MIPI rows
 * built here from the RAW10/RAW12 definitions, not with hal_pack_row), row sizes,
 * hal_pack_row against hal_frame_pixel, status names and the monotonic clock. */
#include "testkit.h"
#include "hal/capture.h"

#include <stdlib.h>
#include <string.h>

/* RAW10: per 4 pixels, 4 bytes of bits 9..2, then one byte of bits 1..0, pixel 0 in
 * bits 1..0. RAW12: per 2 pixels, 2 bytes of bits 11..4, then a byte of bits 3..0,
 * pixel 0 in bits 3..0. A partial last group is zero-padded. */
static void mipi_raw10(const uint16_t *v, int w, uint8_t *out)
{
    for (int g = 0; g < (w + 3) / 4; g++) {
        out[5 * g + 4] = 0;
        for (int k = 0; k < 4; k++) {
            int x = 4 * g + k;
            unsigned p = x < w ? v[x] : 0;
            out[5 * g + k] = (uint8_t)(p >> 2);
            out[5 * g + 4] |= (uint8_t)((p & 3u) << (2 * k));
        }
    }
}

static void mipi_raw12(const uint16_t *v, int w, uint8_t *out)
{
    for (int g = 0; g < (w + 1) / 2; g++) {
        unsigned a = v[2 * g], b = 2 * g + 1 < w ? v[2 * g + 1] : 0;
        out[3 * g] = (uint8_t)(a >> 4);
        out[3 * g + 1] = (uint8_t)(b >> 4);
        out[3 * g + 2] = (uint8_t)((a & 15u) | (b & 15u) << 4);
    }
}

static uint32_t rng(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return *s >> 8;
}

static void test_row_bytes_count_whole_packed_groups(void **state)
{
    for (int w = 1; w <= 13; w++) {
        assert_int_equal(hal_row_bytes(HAL_PIX_Y8, w), (size_t)w);
        assert_int_equal(hal_row_bytes(HAL_PIX_Y16, w), (size_t)(2 * w));
        assert_int_equal(hal_row_bytes(HAL_PIX_Y10P, w), (size_t)(5 * ((w + 3) / 4)));
        assert_int_equal(hal_row_bytes(HAL_PIX_Y12P, w), (size_t)(3 * ((w + 1) / 2)));
    }
    assert_int_equal(hal_row_bytes(HAL_PIX_Y10P, 1280), 1600u);
    assert_int_equal(hal_row_bytes(HAL_PIX_Y12P, 1280), 1920u);
    assert_int_equal(hal_row_bytes((hal_pixfmt)99, 10), 0u);
    assert_int_equal(hal_row_bytes(HAL_PIX_Y8, -3), 0u);
}

/* Every value of every format, at widths that end in a partial group, read back from
 * rows with padding between them (stride > row bytes, padding filled with 0xff). */
static void test_pixel_access_reads_every_value_of_every_format(void **state)
{
    const hal_pixfmt fmts[5] = {HAL_PIX_Y8, HAL_PIX_Y16, HAL_PIX_Y10P, HAL_PIX_Y12P, HAL_PIX_YUYV};
    const int bits[5] = {8, 16, 10, 12, 8};
    const int widths[3] = {1, 7, 1027};
    for (int f = 0; f < 5; f++) {
        for (int wi = 0; wi < 3; wi++) {
            int w = widths[wi], h = 64;
            size_t rb = hal_row_bytes(fmts[f], w);
            int stride = (int)rb + 3;
            uint8_t *buf = malloc((size_t)stride * (size_t)h);
            memset(buf, 0xff, (size_t)stride * (size_t)h);
            uint16_t *v = malloc((size_t)(w * h) * sizeof *v);
            uint32_t s = (uint32_t)(f * 10 + wi);
            for (int i = 0; i < w * h; i++) {
                v[i] = (uint16_t)((i < (1 << bits[f]) ? (uint32_t)i : rng(&s)) & ((1u << bits[f]) - 1u));
            }
            for (int j = 0; j < h; j++) {
                uint8_t *row = buf + (size_t)j * (size_t)stride;
                const uint16_t *vr = v + j * w;
                switch (fmts[f]) {
                case HAL_PIX_Y8:
                    for (int i = 0; i < w; i++) row[i] = (uint8_t)vr[i];
                    break;
                case HAL_PIX_Y16:
                    for (int i = 0; i < w; i++) {
                        row[2 * i] = (uint8_t)(vr[i] & 0xff);
                        row[2 * i + 1] = (uint8_t)(vr[i] >> 8);
                    }
                    break;
                case HAL_PIX_Y10P: mipi_raw10(vr, w, row); break;
                case HAL_PIX_Y12P: mipi_raw12(vr, w, row); break;
                case HAL_PIX_YUYV:
                    /* Y0 U Y1 V: luma in every second byte, chroma between */
                    for (int i = 0; i < w; i++) {
                        row[2 * i] = (uint8_t)vr[i];
                        row[2 * i + 1] = (uint8_t)(0x5a + i);
                    }
                    assert_int_equal(rb, (size_t)(w + 1) / 2 * 4); /* whole pairs */
                    break;
                }
            }
            hal_frame fr;
            memset(&fr, 0, sizeof fr);
            fr.data = buf;
            fr.size = (size_t)stride * (size_t)h;
            fr.width = w;
            fr.height = h;
            fr.stride = stride;
            fr.format = fmts[f];
            fr.bit_depth = bits[f];
            for (int j = 0; j < h; j++) {
                for (int i = 0; i < w; i++) {
                    uint16_t got = hal_frame_pixel(&fr, i, j);
                    if (got != v[j * w + i]) {
                        fail_msg("format %d width %d pixel (%d, %d): expected %u, got %u", fmts[f],
                                 w, i, j, v[j * w + i], got);
                    }
                }
            }
            free(v);
            free(buf);
        }
    }
}

static void test_pack_row_is_what_pixel_access_reads(void **state)
{
    const hal_pixfmt fmts[5] = {HAL_PIX_Y8, HAL_PIX_Y16, HAL_PIX_Y10P, HAL_PIX_Y12P, HAL_PIX_YUYV};
    const int bits[5] = {8, 16, 10, 12, 8};
    uint32_t s = 3;
    for (int f = 0; f < 5; f++) {
        for (int w = 1; w <= 9; w++) {
            uint16_t v[9];
            for (int i = 0; i < w; i++) v[i] = (uint16_t)(rng(&s) & ((1u << bits[f]) - 1u));
            uint8_t row[32], ref[32];
            memset(row, 0xaa, sizeof row);
            assert_ok(hal_pack_row(fmts[f], v, w, row));
            size_t rb = hal_row_bytes(fmts[f], w);
            assert_int_equal(row[rb], 0xaa); /* nothing written past the row */
            if (fmts[f] == HAL_PIX_Y10P) {
                mipi_raw10(v, w, ref);
                assert_memory_equal(row, ref, rb);
            } else if (fmts[f] == HAL_PIX_Y12P) {
                mipi_raw12(v, w, ref);
                assert_memory_equal(row, ref, rb);
            }
            hal_frame fr = {.data = row, .size = rb, .width = w, .height = 1, .stride = (int)rb,
                            .format = fmts[f], .bit_depth = bits[f]};
            for (int i = 0; i < w; i++) assert_int_equal(hal_frame_pixel(&fr, i, 0), v[i]);
        }
    }
    uint16_t big[2] = {0, 1024};
    uint8_t out[8];
    assert_int_equal(hal_pack_row(HAL_PIX_Y10P, big, 2, out), HAL_EINVAL);
    big[1] = 4096;
    assert_int_equal(hal_pack_row(HAL_PIX_Y12P, big, 2, out), HAL_EINVAL);
    big[1] = 256;
    assert_int_equal(hal_pack_row(HAL_PIX_Y8, big, 2, out), HAL_EINVAL);
    assert_int_equal(hal_pack_row((hal_pixfmt)0, big, 2, out), HAL_EINVAL);
}

static void test_every_status_has_a_distinct_name(void **state)
{
    const int codes[] = {HAL_OK, HAL_EIO, HAL_EAGAIN, HAL_EINTR, HAL_ENOMEM, HAL_EBUSY,
                         HAL_ENODEV, HAL_EINVAL, HAL_ETIMEDOUT, HAL_EEND, HAL_ESTATE, HAL_EFORMAT};
    size_t n = sizeof codes / sizeof codes[0];
    const char *unknown = hal_strerror(-12345);
    assert_non_null(unknown);
    for (size_t i = 0; i < n; i++) {
        const char *a = hal_strerror(codes[i]);
        assert_non_null(a);
        assert_true(strcmp(a, unknown) != 0);
        for (size_t j = 0; j < i; j++) assert_true(strcmp(a, hal_strerror(codes[j])) != 0);
    }
}

static void test_monotonic_clock_advances_by_the_sleep(void **state)
{
    const hal_clock clk = {&hal_clock_monotonic_ops, NULL};
    int64_t t0 = clk.ops->now_us(clk.ctx);
    clk.ops->sleep_us(clk.ctx, 3000);
    int64_t t1 = clk.ops->now_us(clk.ctx);
    if (!(t1 - t0 >= 3000 && t1 - t0 < 1000000)) {
        fail_msg("slept 3000 us, the clock moved %lld us", (long long)(t1 - t0));
    }
    clk.ops->sleep_us(clk.ctx, -5); /* returns at once */
    assert_true(clk.ops->now_us(clk.ctx) >= t1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_row_bytes_count_whole_packed_groups),
        cmocka_unit_test(test_pixel_access_reads_every_value_of_every_format),
        cmocka_unit_test(test_pack_row_is_what_pixel_access_reads),
        cmocka_unit_test(test_every_status_has_a_distinct_name),
        cmocka_unit_test(test_monotonic_clock_advances_by_the_sleep),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
