/*
 * fuzz-seeds CAPTURE OUT: writes the fuzzers' seed corpora under OUT/<target>/ from a
 * capture the simulator rendered (CAPTURE, `woundsim render`) and from the code:
 *   manifest/  the capture's capture.json
 *   netpbm/    its frame (P5, 16-bit), truth mask (P5, 8-bit), photo (P6) and truth depth
 *              (Pf, little-endian), plus small images of each kind written here, a
 *              big-endian Pf and a P6 at 16 bits
 *   outline/   the capture's outline as an outline file, and a triangle
 *   scene/     every built-in scene as JSON
 *   record/    the record of a measurement of the simulated bowl (sim:bowl-plane), and
 *              one without a model
 * Exit status 0, or 1 with the reason.
 */
#include "fw/measure.h"
#include "fw/scan.h"
#include "hal/backend.h"
#include "hal/capture.h"
#include "pdecore/record.h"
#include "sim/scene.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static const char *g_out;

static int die(const char *what, const char *why)
{
    fprintf(stderr, "fuzz-seeds: %s: %s\n", what, why);
    exit(1);
}

static const char *path(const char *target, const char *name)
{
    static char p[4400];
    snprintf(p, sizeof p, "%s/%s", g_out, target);
    mkdir(p, 0755);
    snprintf(p, sizeof p, "%s/%s/%s", g_out, target, name);
    return p;
}

static void put(const char *target, const char *name, const void *data, size_t n)
{
    const char *p = path(target, name);
    FILE *f = fopen(p, "wb");
    if (f == NULL || fwrite(data, 1, n, f) != n || fclose(f) != 0) {
        die(p, strerror(errno));
    }
}

static void copy(const char *dir, const char *file, const char *target, const char *name)
{
    char from[4400];
    snprintf(from, sizeof from, "%s/%s", dir, file);
    FILE *f = fopen(from, "rb");
    if (f == NULL) {
        die(from, strerror(errno));
    }
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = malloc((size_t)n + 1);
    if (buf == NULL || fread(buf, 1, (size_t)n, f) != (size_t)n) {
        die(from, "cannot read");
    }
    fclose(f);
    put(target, name, buf, (size_t)n);
    free(buf);
}

static void netpbm_seeds(void)
{
    uint16_t px[15];
    for (int i = 0; i < 15; i++) {
        px[i] = (uint16_t)(i * 4369);
    }
    if (hal_pgm_write(path("netpbm", "small16.pgm"), 5, 3, 65535, px) != 0) die("small16.pgm", "write");
    for (int i = 0; i < 15; i++) {
        px[i] = (uint16_t)(i * 17);
    }
    if (hal_pgm_write(path("netpbm", "small8.pgm"), 5, 3, 255, px) != 0) die("small8.pgm", "write");
    uint8_t rgb[3 * 8];
    for (int i = 0; i < 24; i++) {
        rgb[i] = (uint8_t)(i * 11);
    }
    if (hal_ppm_write(path("netpbm", "small.ppm"), 4, 2, rgb) != 0) die("small.ppm", "write");
    float v[6] = {1.5f, -2.0f, 0.0f, 150.25f, 1e-3f, 3.0f};
    if (hal_pfm_write(path("netpbm", "small-le.pfm"), 3, 2, v) != 0) die("small-le.pfm", "write");
    /* big-endian Pf (positive scale), made here byte by byte */
    char be[64 + 24];
    int h = snprintf(be, 64, "Pf\n3 2\n1.0\n");
    for (int i = 0; i < 6; i++) {
        uint32_t u;
        memcpy(&u, &v[i], 4);
        for (int b = 0; b < 4; b++) {
            be[h + 4 * i + b] = (char)(u >> (24 - 8 * b));
        }
    }
    put("netpbm", "small-be.pfm", be, (size_t)h + 24);
    /* a P6 at 16 bits, with a comment in its header */
    char p6[64 + 12];
    int h6 = snprintf(p6, 64, "P6\n# sixteen bits\n2 1\n65535\n");
    for (int i = 0; i < 12; i++) {
        p6[h6 + i] = (char)(i * 23);
    }
    put("netpbm", "p6-16.ppm", p6, (size_t)h6 + 12);
}

static void outline_seeds(const hal_capture *cap)
{
    size_t n = 64 + (size_t)cap->outline_n * 64;
    char *t = malloc(n), *p = t;
    p += sprintf(p, "[");
    for (int i = 0; i < cap->outline_n; i++) {
        p += sprintf(p, "%s[%.17g, %.17g]", i ? ", " : "", cap->outline[i][0], cap->outline[i][1]);
    }
    p += sprintf(p, "]\n");
    put("outline", "capture.json", t, (size_t)(p - t));
    free(t);
    const char *tri = "[[490, 310], [790.5, 490], [7.9e2, 310]]";
    put("outline", "triangle.json", tri, strlen(tri));
}

static void scene_seeds(void)
{
    for (int i = 0; i < sim_scene_builtin_count(); i++) {
        sim_scene sc;
        if (sim_scene_builtin(sim_scene_builtin_name(i), &sc) != 0) die(sim_scene_builtin_name(i), "builtin");
        char *js = sim_scene_to_json(&sc);
        char name[128];
        snprintf(name, sizeof name, "%s.json", sim_scene_builtin_name(i));
        put("scene", name, js, strlen(js));
        free(js);
    }
    const char *over = "{\"builtin\": \"bowl-plane\", \"seed\": 7, \"pose\": {\"distance_mm\": 160}}";
    put("scene", "override.json", over, strlen(over));
}

static void record_seeds(void)
{
    char err[512] = "";
    hal_device dev;
    const hal_backend *b = NULL;
    if (hal_device_open("sim:bowl-plane,seed=1", &dev, &b, err, sizeof err) != 0) die("sim", err);
    fw_scan s;
    if (fw_scan_run(&dev, NULL, &s, err, sizeof err) != 0) die("scan", err);
    fw_measure_opts mo = fw_measure_defaults();
    static fw_measurement m;
    if (fw_measure(&s, dev.capture, &mo, &m, err, sizeof err) != 0) die("measure", err);
    put("record", "bowl.bin", m.record, m.record_bytes);
    fw_measurement_free(&m);
    fw_scan_free(&s);
    b->close(&dev);
    pde_record r;
    memset(&r, 0, sizeof r);
    r.captured_at = 1797238200;
    r.present = 1u << PDE_REC_AREA;
    r.value[PDE_REC_AREA] = 219.91;
    uint8_t buf[256];
    size_t len = 0;
    if (pde_record_encode(&r, buf, sizeof buf, &len) != 0) die("record", "encode");
    put("record", "metrics-only.bin", buf, len);
}

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: fuzz-seeds CAPTURE OUT\n");
        return 2;
    }
    g_out = argv[2];
    mkdir(g_out, 0755);
    static hal_capture cap;
    char err[512] = "";
    if (hal_capture_read(argv[1], &cap, err, sizeof err) != 0) die(argv[1], err);
    copy(argv[1], HAL_CAPTURE_MANIFEST, "manifest", "capture.json");
    copy(argv[1], cap.frames[0].file, "netpbm", "frame.pgm");
    if (cap.truth_mask[0]) copy(argv[1], cap.truth_mask, "netpbm", "mask.pgm");
    if (cap.truth_depth[0]) copy(argv[1], cap.truth_depth, "netpbm", "depth.pfm");
    if (cap.photo[0]) copy(argv[1], cap.photo, "netpbm", "photo.ppm");
    netpbm_seeds();
    outline_seeds(&cap);
    scene_seeds();
    record_seeds();
    hal_capture_free(&cap);
    return 0;
}
