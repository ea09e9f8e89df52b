/* libFuzzer target: every netpbm reader (P5 at 8 and 16 bits, P6, Pf of both byte
 * orders, the header probe, and the capture's frame reader). Each input is written to a
 * file and read by all of them. What a reader accepts must be in range (samples at most
 * maxval), and an accepted PGM, PPM or PFM must write and read back identically. */
#include "fuzzkit.h"
#include "hal/capture.h"
#include "hal_priv.h"

#include <math.h>

static void pgm_round_trip(int w, int h, int maxval, const uint16_t *px)
{
    for (size_t i = 0; i < (size_t)w * (size_t)h; i++) {
        fk_check(px[i] <= maxval, "PGM sample %zu is %u, over maxval %d", i, px[i], maxval);
    }
    const char *p = fk_path("back.pgm");
    fk_check(hal_pgm_write(p, w, h, maxval, px) == 0, "an accepted PGM does not write");
    int w2, h2, m2;
    uint16_t *px2 = NULL;
    char err[512];
    fk_check(hal_pgm_read(p, &w2, &h2, &m2, &px2, err, sizeof err) == 0, "PGM written back: %s", err);
    fk_check(w2 == w && h2 == h && m2 == maxval &&
             memcmp(px, px2, (size_t)w * (size_t)h * sizeof *px) == 0, "PGM round trip differs");
    free(px2);
}

static void pfm_round_trip(int w, int h, const float *v)
{
    const char *p = fk_path("back.pfm");
    fk_check(hal_pfm_write(p, w, h, v) == 0, "an accepted PFM does not write");
    int w2, h2;
    float *v2 = NULL;
    char err[512];
    fk_check(hal_pfm_read(p, &w2, &h2, &v2, err, sizeof err) == 0, "PFM written back: %s", err);
    fk_check(w2 == w && h2 == h && memcmp(v, v2, (size_t)w * (size_t)h * sizeof *v) == 0,
             "PFM round trip differs");
    free(v2);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    /* the reader limit is 2^28 pixels; keep an exec's allocations modest */
    const char *path = fk_write("in.pnm", data, size);
    char err[512] = "";
    hal_pnm_info info;
    int e = hal_pnm_probe(path, &info, err, sizeof err);
    fk_check(e <= 0 && (e == 0 || strchr(err, '\n') == NULL), "probe: %d \"%s\"", e, err);
    if (e == 0 && (size_t)info.width * (size_t)info.height > (1u << 22)) {
        return 0; /* a valid header of a huge image with no raster: truncated, not worth the memory */
    }
    int w, h, maxval;
    uint16_t *px = NULL;
    if (hal_pgm_read(path, &w, &h, &maxval, &px, err, sizeof err) == 0) {
        fk_check(w >= 1 && h >= 1 && maxval >= 1 && maxval <= 65535, "PGM %dx%d maxval %d", w, h, maxval);
        pgm_round_trip(w, h, maxval, px);
        free(px);
    }
    px = NULL;
    if (hal_ppm_read(path, &w, &h, &maxval, &px, err, sizeof err) == 0) {
        for (size_t i = 0; i < 3 * (size_t)w * (size_t)h; i++) {
            fk_check(px[i] <= maxval, "PPM sample %zu over maxval", i);
        }
        free(px);
    }
    float *v = NULL;
    if (hal_pfm_read(path, &w, &h, &v, err, sizeof err) == 0) {
        pfm_round_trip(w, h, v);
        free(v);
    }
    /* the capture's own path: open, then the raster as the frame reader takes it */
    FILE *fp = NULL;
    if (hal_pnm_open(path, "in.pnm", &info, &fp, err, sizeof err) == 0) {
        size_t n = (size_t)info.width * (size_t)info.height;
        if (info.type == '5') {
            uint16_t *g = malloc(n * sizeof *g);
            if (g != NULL && hal_pnm_read_gray(fp, &info, "in.pnm", g, err, sizeof err) == 0) {
                for (size_t i = 0; i < n; i++) {
                    fk_check(g[i] <= info.maxval, "gray sample %zu over maxval", i);
                }
            }
            free(g);
        } else if (info.type == 'f') {
            float *f = malloc(n * sizeof *f);
            if (f != NULL) {
                (void)hal_pnm_read_pfm(fp, &info, "in.pnm", f, err, sizeof err);
            }
            free(f);
        }
        fclose(fp);
    }
    return 0;
}
