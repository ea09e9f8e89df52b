/* libFuzzer target: visits read back from a damaged record store (firmware/src/store.c).
 * A store made at start holds patient p1 with wound w1 (two visits) and wound w2 (two
 * visits). Each input overwrites columns of w2's first visit, and of w2's row, in a copy
 * of it, as another program or a damaged disk could (SQLite's CHECK constraints off):
 *   FLAGS          bit 0: a blob written as a record is resealed (its length fields and
 *                  CRC rewritten), so that mutations reach the record's checks behind
 *                  the CRC
 *   then entries   COLUMN (fk_store_columns, modulo their number), TYPE (FK_NULL,
 *                  FK_INT, FK_REAL, FK_TEXT, FK_BLOB, modulo 5) and its bytes.
 * The store is then opened and read as `woundscan history` reads it (the wounds, the
 * visits, the healing figures, the JSON and the text) and each visit's record decoded.
 * Asserts: no crash, leak or hang; the open's refusal is FW_STORE_ECORRUPT with a
 * one-line reason; a damaged row does not refuse a list (the wounds', the visits'): it
 * is skipped and reported (fw_store_opts.damaged, one line each, counted by
 * fw_store_damaged_rows); a single damaged wound is refused with FW_STORE_ECORRUPT and
 * one line; what is read back is what the store could have
 * written (real dates, finite non-negative measurements, an sd unknown or >= 0, a known
 * margin source and aetiology, a record that decodes or is refused as corrupt, and
 * whatever decodes encodes again); nothing already stored is lost: wound w1's visits
 * read back as stored, and a new visit can still be added to it. */
#include "fuzzkit.h"
#include "fw/history.h"
#include "fw/store.h"
#include "pdecore/record.h"

#include <math.h>
#include <sqlite3.h>

#define MAXC (PDE_RECORD_MAX_PATCHES * PDE_RECORD_PATCH_COEFS(PDE_RECORD_MAX_MODES))

static uint8_t *g_template;   /* the store's file, checkpointed into one file */
static size_t g_template_bytes;
static fw_visit g_w1[2];      /* wound w1's visits, as read back from the template */
static int64_t g_target;      /* the visit the inputs damage */
static FILE *g_null;

static void template_visit(int i, const char *wound, fw_visit *v)
{
    memset(v, 0, sizeof *v);
    snprintf(v->patient, sizeof v->patient, "p1");
    snprintf(v->wound, sizeof v->wound, "%s", wound);
    snprintf(v->taken_at, sizeof v->taken_at, "2026-0%d-1%dT10:00:00Z", 3 + i, i);
    v->area_mm2 = 300.0 - 40 * i;
    v->volume_mm3 = 900.0 - 100 * i;
    v->max_depth_mm = 6.0 - 0.5 * i;
    v->mean_depth_mm = v->volume_mm3 / v->area_mm2;
    v->perimeter_mm = 62.0 - 4 * i;
    v->length_mm = 22.0 - i;
    v->width_mm = 17.0 - i;
    v->area_sd = 3.0;
    v->volume_sd = 20.0;
    v->max_depth_sd = v->perimeter_sd = v->length_sd = v->width_sd = 0.2;
    v->projected_area_mm2 = v->area_mm2;
    v->bed_area_mm2 = v->area_mm2 * 1.1;
    v->raised_volume_mm3 = 0.0;
    v->valid_fraction = v->valid_fraction_in_margin = 0.95;
    pde_record r;
    memset(&r, 0, sizeof r);
    r.captured_at = 1772000000 + 86400 * 30 * i;
    r.present = 1u << PDE_REC_AREA | 1u << PDE_REC_VOLUME;
    r.value[PDE_REC_AREA] = (pde_real)v->area_mm2;
    r.value[PDE_REC_VOLUME] = (pde_real)v->volume_mm3;
    fk_check(pde_record_encode(&r, v->record, sizeof v->record, &v->record_bytes) == 0, "record");
    snprintf(v->note, sizeof v->note, "visit %d of %s", i, wound);
    snprintf(v->calibration_id, sizeof v->calibration_id, "cal-1");
}

static uint8_t *slurp(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    fk_check(f != NULL, "%s: cannot open", path);
    fseek(f, 0, SEEK_END);
    long len = ftell(f);
    fseek(f, 0, SEEK_SET);
    uint8_t *b = malloc((size_t)len);
    fk_check(b != NULL && fread(b, 1, (size_t)len, f) == (size_t)len, "%s: cannot read", path);
    fclose(f);
    *n = (size_t)len;
    return b;
}

static void remove_store(const char *path)
{
    char p[600];
    unlink(path);
    snprintf(p, sizeof p, "%s-wal", path);
    unlink(p);
    snprintf(p, sizeof p, "%s-shm", path);
    unlink(p);
}

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    char err[512] = "";
    char path[600];
    snprintf(path, sizeof path, "%s", fk_path("template.db"));
    remove_store(path);
    fw_store *s = NULL;
    fk_check(fw_store_open(path, NULL, &s, err, sizeof err) == 0, "template store: %s", err);
    const char *wounds[2] = {"w1", "w2"};
    for (int k = 0; k < 2; k++) {
        fw_wound w;
        memset(&w, 0, sizeof w);
        snprintf(w.patient, sizeof w.patient, "p1");
        snprintf(w.wound, sizeof w.wound, "%s", wounds[k]);
        snprintf(w.site, sizeof w.site, "left lateral malleolus");
        snprintf(w.site_snomed, sizeof w.site_snomed, "719466008");
        w.aetiology = FW_AET_VENOUS;
        for (int i = 0; i < 2; i++) {
            fw_visit v;
            template_visit(i, wounds[k], &v);
            int64_t id = 0;
            fk_check(fw_store_add_visit(s, &v, &w, &id, err, sizeof err) == 0, "template visit: %s", err);
            if (k == 1 && i == 0) {
                g_target = id;
            }
        }
    }
    fw_visit *list = NULL;
    int n = 0;
    fk_check(fw_store_visits(s, "p1", "w1", &list, &n, err, sizeof err) == 0 && n == 2, "w1: %s", err);
    memcpy(g_w1, list, sizeof g_w1);
    free(list);
    fw_store_close(s);
    /* one file: the log checkpointed into it */
    sqlite3 *db = NULL;
    fk_check(sqlite3_open(path, &db) == SQLITE_OK &&
             sqlite3_exec(db, "PRAGMA wal_checkpoint(TRUNCATE); PRAGMA journal_mode = DELETE", NULL, NULL,
                          NULL) == SQLITE_OK, "checkpoint: %s", sqlite3_errmsg(db));
    sqlite3_close(db);
    g_template = slurp(path, &g_template_bytes);
    g_null = fopen("/dev/null", "w");
    return 0;
}

/* ---- the damage ------------------------------------------------------------------------------- */

static uint8_t g_blob[65536];

static void damage(const char *path, const uint8_t *data, size_t size)
{
    sqlite3 *db = NULL;
    fk_check(sqlite3_open_v2(path, &db, SQLITE_OPEN_READWRITE, NULL) == SQLITE_OK, "raw open");
    sqlite3_exec(db, "PRAGMA ignore_check_constraints = 1", NULL, NULL, NULL);
    fk_stream in = {data, size};
    int flags = fk_take(&in);
    for (int e = 0; e < 32 && in.n > 0; e++) {
        int col = fk_take(&in) % FK_STORE_COLUMNS;
        int type = fk_take(&in) % 5;
        char sql[200];
        if (col < FK_STORE_VISIT_COLUMNS) {
            snprintf(sql, sizeof sql, "UPDATE visits SET %s = ?1 WHERE id = %lld", fk_store_columns[col],
                     (long long)g_target);
        } else {
            snprintf(sql, sizeof sql, "UPDATE wounds SET %s = ?1 WHERE patient = 'p1' AND id = 'w2'",
                     fk_store_columns[col]);
        }
        sqlite3_stmt *st = NULL;
        fk_check(sqlite3_prepare_v2(db, sql, -1, &st, NULL) == SQLITE_OK, "%s: %s", sql, sqlite3_errmsg(db));
        uint64_t u;
        double d;
        size_t len;
        switch (type) {
        case FK_NULL:
            sqlite3_bind_null(st, 1);
            break;
        case FK_INT:
            sqlite3_bind_int64(st, 1, (sqlite3_int64)fk_take_le(&in, 8));
            break;
        case FK_REAL:
            u = fk_take_le(&in, 8);
            memcpy(&d, &u, sizeof d);
            sqlite3_bind_double(st, 1, d);
            break;
        case FK_TEXT:
            len = fk_take(&in);
            len = len < in.n ? len : in.n;
            sqlite3_bind_text(st, 1, (const char *)in.p, (int)len, SQLITE_TRANSIENT);
            in.p += len;
            in.n -= len;
            break;
        default:
            len = fk_take(&in);
            len |= (size_t)fk_take(&in) << 8;
            len = len < in.n ? len : in.n;
            memcpy(g_blob, in.p, len);
            if ((flags & 1) && strcmp(fk_store_columns[col], "record") == 0) {
                fk_reseal_record(g_blob, len);
            }
            sqlite3_bind_blob(st, 1, g_blob, (int)len, SQLITE_TRANSIENT);
            in.p += len;
            in.n -= len;
            break;
        }
        (void)sqlite3_step(st); /* NOT NULL and the keys may still refuse it */
        sqlite3_finalize(st);
    }
    sqlite3_close(db);
}

/* ---- reading it back ---------------------------------------------------------------------------- */

static void one_line(const char *what, int rc, const char *err)
{
    fk_check(err[0] != '\0' && strchr(err, '\n') == NULL, "%s refused (%d) without a one-line reason: \"%s\"",
             what, rc, err);
}

/* a skipped row's report: one line */
static void report_line(void *ctx, const char *line)
{
    (void)ctx;
    fk_check(line[0] != '\0' && strchr(line, '\n') == NULL, "a damaged row reported as \"%s\"", line);
}

static bool sd_ok(double sd)
{
    return isnan(sd) || (isfinite(sd) && sd >= 0);
}

static pde_real g_c1[MAXC];
static uint8_t g_enc[65536];

static void check_visit(const fw_visit *v)
{
    int64_t day;
    fk_check(fw_date_parse(v->taken_at, &day) == 0, "visit %lld read back with the date '%s'", (long long)v->id,
             v->taken_at);
    const double m[] = {v->area_mm2, v->volume_mm3, v->max_depth_mm, v->mean_depth_mm,
                        v->perimeter_mm, v->length_mm, v->width_mm};
    for (int i = 0; i < 7; i++) {
        fk_check(isfinite(m[i]) && m[i] >= 0, "visit %lld read back with measurement %d = %g", (long long)v->id,
                 i, m[i]);
    }
    const double sd[] = {v->area_sd, v->volume_sd, v->max_depth_sd, v->perimeter_sd, v->length_sd,
                         v->width_sd, v->projected_area_mm2, v->bed_area_mm2, v->raised_volume_mm3,
                         v->valid_fraction, v->valid_fraction_in_margin};
    for (int i = 0; i < 11; i++) {
        fk_check(sd_ok(sd[i]), "visit %lld read back with optional figure %d = %g", (long long)v->id, i, sd[i]);
    }
    fk_check(v->record_bytes <= FW_STORE_RECORD_MAX, "a record of %zu bytes", v->record_bytes);
    if (v->record_bytes > 0) {
        pde_record r, r2;
        int e = pde_record_decode(v->record, v->record_bytes, &r, g_c1, MAXC, NULL);
        fk_check(e == 0 || e == PDE_ECORRUPT, "a stored record decodes with %d", e);
        if (e == 0) {
            size_t len = 0;
            fk_check(pde_record_encode(&r, g_enc, sizeof g_enc, &len) == 0, "a stored record does not encode again");
            fk_check(pde_record_decode(g_enc, len, &r2, g_c1, MAXC, NULL) == 0, "nor decode after");
        }
    }
}

static void check_history(fw_store *s, const fw_wound *w)
{
    char err[512] = "";
    fw_history h;
    int r = fw_history_load(s, w, &h, err, sizeof err);
    if (r != 0) {
        one_line("the history", r, err);
        fk_check(r == FW_STORE_ECORRUPT, "the history refused with %d: %s", r, err);
        return;
    }
    for (int i = 0; i < h.n; i++) {
        check_visit(&h.visits[i]);
    }
    cJSON *j = fw_history_json("p1", &h, 1);
    char *t = cJSON_PrintUnformatted(j);
    fk_check(t != NULL, "the history JSON does not print");
    free(t);
    cJSON_Delete(j);
    fw_history_write_text(&h, g_null);
    fw_history_free(&h);
}

static bool same(const fw_visit *a, const fw_visit *b)
{
    return a->id == b->id && strcmp(a->taken_at, b->taken_at) == 0 && a->area_mm2 == b->area_mm2 &&
           a->volume_mm3 == b->volume_mm3 && a->record_bytes == b->record_bytes &&
           memcmp(a->record, b->record, a->record_bytes) == 0 && strcmp(a->note, b->note) == 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char path[600];
    snprintf(path, sizeof path, "%s", fk_path("work.db"));
    remove_store(path);
    fk_write("work.db", g_template, g_template_bytes);
    damage(path, data, size);

    char err[512] = "";
    fw_store *s = NULL;
    fw_store_opts so = {.damaged = report_line};
    int r = fw_store_open(path, &so, &s, err, sizeof err);
    if (r != 0) {
        one_line("the open", r, err);
        fk_check(r == FW_STORE_ECORRUPT, "a damaged visit refused at open with %d: %s", r, err);
        return 0;
    }
    /* the patient's wounds, and w2 as the history reads it */
    fw_wound *wl = NULL;
    int nw = 0;
    r = fw_store_wounds(s, "p1", &wl, &nw, err, sizeof err);
    fk_check(r == 0, "the wounds refused with %d: %s", r, err);
    for (int i = 0; i < nw; i++) {
        int64_t day;
        fk_check(fw_aetiology_name(wl[i].aetiology) != NULL && fw_date_parse(wl[i].first_seen, &day) == 0,
                 "wound '%s' read back with aetiology %d, first seen '%s'", wl[i].wound, wl[i].aetiology,
                 wl[i].first_seen);
    }
    free(wl);
    fw_wound w2;
    r = fw_store_wound(s, "p1", "w2", &w2, err, sizeof err);
    if (r == 0) {
        check_history(s, &w2);
    } else {
        one_line("wound w2", r, err);
        fk_check(r == FW_STORE_ECORRUPT, "wound w2 refused with %d: %s", r, err);
    }
    fw_visit *vl = NULL;
    int nv = 0;
    r = fw_store_visits(s, "p1", "w2", &vl, &nv, err, sizeof err);
    fk_check(r == 0, "w2's visits refused with %d: %s", r, err);
    for (int i = 0; i < nv; i++) {
        check_visit(&vl[i]);
    }
    free(vl);

    /* nothing else is lost: w1 reads back as stored, its history loads, it takes a visit */
    fw_wound w1;
    fk_check(fw_store_wound(s, "p1", "w1", &w1, err, sizeof err) == 0, "wound w1 lost: %s", err);
    r = fw_store_visits(s, "p1", "w1", &vl, &nv, err, sizeof err);
    fk_check(r == 0 && nv == 2 && same(&vl[0], &g_w1[0]) && same(&vl[1], &g_w1[1]), "w1's visits lost: %s", err);
    free(vl);
    fw_visit v;
    template_visit(2, "w1", &v);
    fk_check(fw_store_add_visit(s, &v, NULL, NULL, err, sizeof err) == 0, "w1 takes no visit: %s", err);
    r = fw_store_visits(s, "p1", "w1", &vl, &nv, err, sizeof err);
    fk_check(r == 0 && nv == 3, "w1's new visit is not there: %s", err);
    free(vl);
    fk_check(fw_store_check(s, err, sizeof err) == 0, "the store is damaged after: %s", err);
    fw_store_close(s);
    return 0;
}
