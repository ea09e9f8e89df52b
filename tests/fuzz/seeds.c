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
 *   store/     that measurement stored as a visit (fw_store_add_visit), its row's columns
 *              as fuzz_store's input (all of them; the record alone, resealed; the date)
 *   v4l2/      fuzz_v4l2's programs: a whole capture (open, exposure, start, dequeue and
 *              requeue, stop, close) in every format the emulator offers, under each of
 *              its faults, and one with hostile driver answers
 * Exit status 0, or 1 with the reason.
 */
#include "fuzzkit.h"
#include "fw/measure.h"
#include "fw/scan.h"
#include "fw/store.h"
#include "hal/backend.h"
#include "hal/capture.h"
#include "pdecore/record.h"
#include "sim/scene.h"
#include "sim/v4l2emu.h"

#include <sqlite3.h>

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

/* ---- store/: a measurement stored as a visit, its row as fuzz_store's entries ------------------ */

static size_t entry(uint8_t *out, sqlite3_stmt *st, int i, int col)
{
    size_t k = 0;
    out[k++] = (uint8_t)col;
    int t = sqlite3_column_type(st, i);
    if (t == SQLITE_INTEGER || t == SQLITE_FLOAT) {
        uint64_t u;
        if (t == SQLITE_INTEGER) {
            u = (uint64_t)sqlite3_column_int64(st, i);
        } else {
            double d = sqlite3_column_double(st, i);
            memcpy(&u, &d, sizeof u);
        }
        out[k++] = t == SQLITE_INTEGER ? FK_INT : FK_REAL;
        for (int b = 0; b < 8; b++) {
            out[k++] = (uint8_t)(u >> (8 * b));
        }
    } else if (t == SQLITE_TEXT) {
        size_t n = (size_t)sqlite3_column_bytes(st, i);
        n = n > 255 ? 255 : n;
        out[k++] = FK_TEXT;
        out[k++] = (uint8_t)n;
        memcpy(out + k, sqlite3_column_text(st, i), n);
        k += n;
    } else if (t == SQLITE_BLOB) {
        size_t n = (size_t)sqlite3_column_bytes(st, i);
        out[k++] = FK_BLOB;
        out[k++] = (uint8_t)n;
        out[k++] = (uint8_t)(n >> 8);
        memcpy(out + k, sqlite3_column_blob(st, i), n);
        k += n;
    } else {
        out[k++] = FK_NULL;
    }
    return k;
}

static void store_seeds(const fw_measurement *m)
{
    const fw_report *r = &m->report;
    static fw_visit v;
    memset(&v, 0, sizeof v);
    snprintf(v.patient, sizeof v.patient, "p1");
    snprintf(v.wound, sizeof v.wound, "w2");
    snprintf(v.taken_at, sizeof v.taken_at, "2026-06-01T10:00:00Z");
    v.area_mm2 = r->m.area_mm2;
    v.volume_mm3 = r->m.volume_mm3;
    v.max_depth_mm = r->m.max_depth_mm;
    v.mean_depth_mm = r->m.mean_depth_mm;
    v.perimeter_mm = r->m.perimeter_mm;
    v.length_mm = r->m.length_mm;
    v.width_mm = r->m.width_mm;
    v.area_sd = r->sd.area_mm2;
    v.volume_sd = r->sd.volume_mm3;
    v.max_depth_sd = r->sd.max_depth_mm;
    v.perimeter_sd = r->sd.perimeter_mm;
    v.length_sd = r->sd.length_mm;
    v.width_sd = r->sd.width_mm;
    v.projected_area_mm2 = r->m.projected_area_mm2;
    v.bed_area_mm2 = r->m.bed_area_mm2;
    v.raised_volume_mm3 = r->m.raised_volume_mm3;
    v.auto_margin = r->margin.automatic;
    v.valid_fraction = r->quality.valid_fraction;
    v.valid_fraction_in_margin = r->quality.valid_fraction_in_margin;
    v.nwarnings = r->quality.nwarnings;
    if (m->record_bytes > sizeof v.record) die("store", "the record is too long for a visit");
    memcpy(v.record, m->record, m->record_bytes);
    v.record_bytes = m->record_bytes;
    snprintf(v.note, sizeof v.note, "simulated bowl, seed 1");
    snprintf(v.calibration_id, sizeof v.calibration_id, "sim-default");
    fw_wound w;
    memset(&w, 0, sizeof w);
    snprintf(w.patient, sizeof w.patient, "p1");
    snprintf(w.wound, sizeof w.wound, "w2");
    snprintf(w.site, sizeof w.site, "left lateral malleolus");
    snprintf(w.site_snomed, sizeof w.site_snomed, "719466008");
    w.aetiology = FW_AET_VENOUS;
    char db[4400], err[512] = "";
    snprintf(db, sizeof db, "%s/store-seed.db", g_out);
    const char *ext[3] = {"", "-wal", "-shm"};
    for (int pass = 0; pass < 2; pass++) {
        for (int i = 0; i < 3; i++) {
            char p[4500];
            snprintf(p, sizeof p, "%s%s", db, ext[i]);
            unlink(p);
        }
        if (pass == 1) {
            break;
        }
        fw_store *s = NULL;
        int64_t id = 0;
        if (fw_store_open(db, NULL, &s, err, sizeof err) != 0 ||
            fw_store_add_visit(s, &v, &w, &id, err, sizeof err) != 0) {
            die("store", err);
        }
        fw_store_close(s);
        /* the stored row, column by column */
        sqlite3 *q = NULL;
        sqlite3_stmt *st = NULL;
        char sql[1200] = "SELECT ";
        for (int c = 0; c < FK_STORE_COLUMNS; c++) {
            size_t n = strlen(sql);
            snprintf(sql + n, sizeof sql - n, "%s%s.%s", c ? ", " : "", c < FK_STORE_VISIT_COLUMNS ? "v" : "w",
                     fk_store_columns[c]);
        }
        size_t n = strlen(sql);
        snprintf(sql + n, sizeof sql - n, " FROM visits v JOIN wounds w ON w.patient = v.patient AND w.id = v.wound");
        if (sqlite3_open(db, &q) != SQLITE_OK || sqlite3_prepare_v2(q, sql, -1, &st, NULL) != SQLITE_OK ||
            sqlite3_step(st) != SQLITE_ROW) {
            die("store", sqlite3_errmsg(q));
        }
        static uint8_t all[65536], one[4096];
        size_t na = 0;
        all[na++] = 0;
        for (int c = 0; c < FK_STORE_COLUMNS; c++) {
            na += entry(all + na, st, c, c);
            const char *col = fk_store_columns[c];
            if (strcmp(col, "record") == 0 || strcmp(col, "taken_at") == 0 || strcmp(col, "first_seen") == 0) {
                one[0] = strcmp(col, "record") == 0; /* the record resealed */
                size_t k = 1 + entry(one + 1, st, c, c);
                char name[64];
                snprintf(name, sizeof name, "%s.bin", col);
                put("store", name, one, k);
            }
        }
        put("store", "visit.bin", all, na);
        sqlite3_finalize(st);
        sqlite3_close(q);
    }
}

/* ---- v4l2/: HAL programs over the emulated driver ---------------------------------------------- */

static void v4l2_seed(const char *name, const char *opts, int sensor, int want_fmt, int want_bits,
                      const uint8_t *answers, size_t nanswers)
{
    /* open; exposure 5 ms at gain 1; start with 4 buffers; 2 x 8 frames dequeued and
     * requeued; one held and given back; stop; close */
    const uint8_t ops[] = {0, 1, 51, 0, 0, 2, 4, 7 | 7 << 3, 7 | 7 << 3, 3, 4, 0, 5, 6};
    uint8_t in[512];
    size_t k = (size_t)snprintf((char *)in, 256, "%s\n", opts);
    in[k++] = (uint8_t)(7 + sizeof ops);
    const uint8_t head[7] = {(uint8_t)sensor, (uint8_t)want_fmt, (uint8_t)want_bits, 64, 0, 40, 0};
    memcpy(in + k, head, 7);
    k += 7;
    memcpy(in + k, ops, sizeof ops);
    k += sizeof ops;
    memcpy(in + k, answers, nanswers);
    put("v4l2", name, in, k + nanswers);
}

static void v4l2_seeds(void)
{
    /* the format asked for: 0 Y8, 1 Y16, 2 Y10P, 3 Y12P, 4 YUYV; the sensor: 0 10 bits,
     * 1 12 bits, 2 16 bits */
    v4l2_seed("y10.bin", "", 0, 1, 10, NULL, 0);
    v4l2_seed("grey.bin", "fmt=GREY", 0, 0, 8, NULL, 0);
    v4l2_seed("y12.bin", "fmt=Y12+GREY", 1, 1, 12, NULL, 0);
    v4l2_seed("y16.bin", "fmt=Y16", 2, 1, 16, NULL, 0);
    v4l2_seed("y10p.bin", "fmt=Y10P", 0, 2, 10, NULL, 0);
    v4l2_seed("y12p.bin", "fmt=Y12P", 1, 3, 12, NULL, 0);
    v4l2_seed("yuyv.bin", "fmt=YUYV", 0, 4, 8, NULL, 0);
    v4l2_seed("grant1.bin", "grant=1", 0, 1, 10, NULL, 0);
    v4l2_seed("grant8.bin", "grant_min=8", 0, 1, 10, NULL, 0);
    for (int f = 0; f < SIM_V4L2EMU_NFAULTS; f++) {
        char name[64], opts[64];
        snprintf(name, sizeof name, "%s.bin", sim_v4l2emu_fault_names[f]);
        snprintf(opts, sizeof opts, "%s=@3+%%5", sim_v4l2emu_fault_names[f]);
        v4l2_seed(name, opts, f % 3, 1, 10 + 2 * (f % 3), NULL, 0);
    }
    /* hostile answers: open, fstat, QUERYCAP honest; S_FMT's bytesperline 1; then the
     * ENUM_FMT list's first fourcc 0 */
    const uint8_t hostile[] = {0, 0, 0, 0xa3, 1, 0, 0, 0, 0xa0, 0, 0, 0, 0};
    v4l2_seed("hostile.bin", "", 0, 1, 10, hostile, sizeof hostile);
    /* the first DQBUF of y10.bin's program is its 25th system call: each of its answer's
     * fields replaced (index, length, offset, bytesused, sequence, flags, seconds,
     * microseconds) */
    static const uint32_t value[8] = {9, 1, 0x100000u, 3, 100, 0x40u, 0x7fffffffu, 0xffffffffu};
    for (int field = 0; field < 8; field++) {
        uint8_t a[24 + 5];
        memset(a, 0, sizeof a);
        a[24] = (uint8_t)(0xa0 + field);
        for (int b = 0; b < 4; b++) {
            a[25 + b] = (uint8_t)(value[field] >> (8 * b));
        }
        char name[64];
        snprintf(name, sizeof name, "dqbuf-%d.bin", field);
        v4l2_seed(name, "", 0, 1, 10, a, sizeof a);
    }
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
    store_seeds(&m);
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
    v4l2_seeds();
    hal_capture_free(&cap);
    return 0;
}
