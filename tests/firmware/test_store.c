/*
 * The record store (fw/store.h): visits stored and read back in date order, the file's
 * mode, the schema migration from an older (version 0) file, and refusals that leave
 * the store exactly as it was: an unknown patient, a future date, bad values, a full
 * disk (a SQLite VFS that fails every write after the N-th), a database locked by
 * another connection, a file that is not a database and one with a damaged page.
 *
 * The crash test forks a writer that commits visits in a loop and reports each one
 * through a pipe once COMMIT has returned, kills it with SIGKILL at a random moment
 * (while it opens, migrates, writes or commits), then checks the store: integrity_check
 * passes, every reported visit is there and complete, no half visit (a wound without
 * its first visit, a visit with other values than written). STORE_KILLS=N sets the
 * number of kills (default 30; `make reliability` runs 250; 0 skips the test, as
 * `make valgrind-quick` does).
 */
#include "testkit.h"
#include "fw/store.h"
#include "pdecore/record.h"

#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <sqlite3.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static char g_dir[64];

static void path_in(char *buf, size_t len, const char *name)
{
    snprintf(buf, len, "%s/%s", g_dir, name);
}

static void remove_db(const char *path)
{
    char p[512];
    unlink(path);
    snprintf(p, sizeof p, "%s-wal", path);
    unlink(p);
    snprintf(p, sizeof p, "%s-shm", path);
    unlink(p);
}

/* a visit whose every value follows from i */
static void make_visit(int i, const char *patient, const char *wound, fw_visit *v)
{
    memset(v, 0, sizeof *v);
    snprintf(v->patient, sizeof v->patient, "%s", patient);
    snprintf(v->wound, sizeof v->wound, "%s", wound);
    int64_t d0;
    fw_date_parse("2026-01-01", &d0);
    fw_date_format(d0 + (i * 37) % 300, v->taken_at);
    strcat(v->taken_at, "T10:00:00Z");
    v->area_mm2 = 100.0 + i;
    v->volume_mm3 = 50.0 + 0.5 * i;
    v->max_depth_mm = 1.0 + 0.01 * i;
    v->mean_depth_mm = v->volume_mm3 / v->area_mm2;
    v->perimeter_mm = 40.0 + 0.1 * i;
    v->length_mm = 15.0 + 0.01 * i;
    v->width_mm = 9.0 + 0.01 * i;
    v->area_sd = 0.5;
    v->volume_sd = NAN;
    v->max_depth_sd = 0.05;
    v->perimeter_sd = 0.3;
    v->length_sd = 0.1;
    v->width_sd = 0.1;
    v->projected_area_mm2 = 98.0 + i;
    v->bed_area_mm2 = 120.0 + i;
    v->raised_volume_mm3 = i % 5 ? 0.25 * i : NAN;
    v->auto_margin = i % 2;
    v->valid_fraction = 0.9;
    v->valid_fraction_in_margin = 0.8;
    v->nwarnings = i % 3;
    v->record_bytes = (size_t)(10 + i % 200);
    for (size_t j = 0; j < v->record_bytes; j++) {
        v->record[j] = (uint8_t)(i * 7 + (int)j);
    }
    snprintf(v->note, sizeof v->note, "visit %d", i);
    snprintf(v->calibration_id, sizeof v->calibration_id, "cal-%d", i % 4);
}

static void make_wound(const char *patient, const char *wound, int aet, fw_wound *w)
{
    memset(w, 0, sizeof *w);
    snprintf(w->patient, sizeof w->patient, "%s", patient);
    snprintf(w->wound, sizeof w->wound, "%s", wound);
    snprintf(w->site, sizeof w->site, "left lateral malleolus");
    snprintf(w->site_snomed, sizeof w->site_snomed, "%s", "719466008");
    w->aetiology = aet;
}

/* true when stored equals written (sd NaN stays NaN) */
static bool same_visit(const fw_visit *a, const fw_visit *b)
{
    const double x[] = {a->area_mm2, a->volume_mm3, a->max_depth_mm, a->mean_depth_mm, a->perimeter_mm,
                        a->length_mm, a->width_mm, a->area_sd, a->max_depth_sd, a->perimeter_sd,
                        a->length_sd, a->width_sd, a->valid_fraction, a->valid_fraction_in_margin};
    const double y[] = {b->area_mm2, b->volume_mm3, b->max_depth_mm, b->mean_depth_mm, b->perimeter_mm,
                        b->length_mm, b->width_mm, b->area_sd, b->max_depth_sd, b->perimeter_sd,
                        b->length_sd, b->width_sd, b->valid_fraction, b->valid_fraction_in_margin};
    for (int i = 0; i < 14; i++) {
        if (x[i] != y[i]) {
            return false;
        }
    }
    if (a->projected_area_mm2 != b->projected_area_mm2 || a->bed_area_mm2 != b->bed_area_mm2 ||
        isnan(a->raised_volume_mm3) != isnan(b->raised_volume_mm3) ||
        (!isnan(a->raised_volume_mm3) && a->raised_volume_mm3 != b->raised_volume_mm3)) {
        return false;
    }
    return isnan(a->volume_sd) == isnan(b->volume_sd) && a->auto_margin == b->auto_margin &&
           a->nwarnings == b->nwarnings && a->record_bytes == b->record_bytes &&
           memcmp(a->record, b->record, a->record_bytes) == 0 && strcmp(a->note, b->note) == 0 &&
           strcmp(a->taken_at, b->taken_at) == 0 && strcmp(a->calibration_id, b->calibration_id) == 0 &&
           strcmp(a->patient, b->patient) == 0 && strcmp(a->wound, b->wound) == 0;
}

/* ---- the whole content of a store as text, to show that a refusal changed nothing -------- */

static int snap_row(void *ctx, int n, char **vals, char **names)
{
    (void)names;
    char **acc = ctx;
    for (int i = 0; i < n; i++) {
        const char *v = vals[i] != NULL ? vals[i] : "NULL";
        size_t old = *acc ? strlen(*acc) : 0;
        char *p = realloc(*acc, old + strlen(v) + 2);
        if (p == NULL) {
            return 1;
        }
        memcpy(p + old, v, strlen(v));
        p[old + strlen(v)] = i + 1 < n ? '|' : '\n';
        p[old + strlen(v) + 1] = '\0';
        *acc = p;
    }
    return 0;
}

static char *snapshot(const char *path)
{
    sqlite3 *db = NULL;
    char *acc = strdup("");
    if (sqlite3_open_v2(path, &db, SQLITE_OPEN_READONLY, NULL) != SQLITE_OK ||
        sqlite3_exec(db,
                     "SELECT * FROM patients ORDER BY id; SELECT * FROM wounds ORDER BY patient, id;"
                     "SELECT id, patient, wound, taken_at, area_mm2, volume_mm3, hex(record), note"
                     " FROM visits ORDER BY id; PRAGMA user_version",
                     snap_row, &acc, NULL) != SQLITE_OK) {
        fail_msg("snapshot of %s: %s", path, sqlite3_errmsg(db));
    }
    sqlite3_close(db);
    return acc;
}

/* a store with two patients' visits, closed */
static void fill_store(const char *path, int nvisits)
{
    remove_db(path);
    fw_store *s = NULL;
    char err[256];
    assert_int_equal(fw_store_open(path, NULL, &s, err, sizeof err), 0);
    for (int i = 0; i < nvisits; i++) {
        fw_visit v;
        fw_wound w;
        const char *p = i % 2 ? "P-0002" : "P-0001";
        make_visit(i, p, "W1", &v);
        make_wound(p, "W1", FW_AET_VENOUS, &w);
        assert_int_equal(fw_store_add_visit(s, &v, &w, NULL, err, sizeof err), 0);
    }
    fw_store_close(s);
}

/* ---- the round trip --------------------------------------------------------------------- */

static void test_roundtrip_sorted(void **state)
{
    (void)state;
    char path[128], err[256];
    path_in(path, sizeof path, "rt.db");
    remove_db(path);
    fw_store *s = NULL;
    assert_int_equal(fw_store_open(path, NULL, &s, err, sizeof err), 0);
    assert_int_equal(fw_store_schema_version(s), FW_STORE_SCHEMA_VERSION);
    assert_int_equal(fw_store_has_patient(s, "P-0001", err, sizeof err), 0);
    fw_wound w;
    make_wound("P-0001", "W1", FW_AET_DIABETIC_FOOT, &w);
    /* entered out of date order: 3, 0, 2, 1 (make_visit's dates grow with i for i < 8) */
    const int order[4] = {3, 0, 2, 1};
    for (int k = 0; k < 4; k++) {
        fw_visit v;
        make_visit(order[k], "P-0001", "W1", &v);
        int64_t id = 0;
        assert_int_equal(fw_store_add_visit(s, &v, &w, &id, err, sizeof err), 0);
        assert_int_equal(id, k + 1);
    }
    assert_int_equal(fw_store_has_patient(s, "P-0001", err, sizeof err), 1);
    fw_visit *list = NULL;
    int n = 0;
    assert_int_equal(fw_store_visits(s, "P-0001", "W1", &list, &n, err, sizeof err), 0);
    assert_int_equal(n, 4);
    for (int i = 0; i < 4; i++) {
        fw_visit v;
        make_visit(i, "P-0001", "W1", &v);
        if (!same_visit(&list[i], &v)) {
            fail_msg("visit %d read back differs (%s, %s)", i, list[i].taken_at, list[i].note);
        }
    }
    free(list);
    fw_wound *wl = NULL;
    assert_int_equal(fw_store_wounds(s, "P-0001", &wl, &n, err, sizeof err), 0);
    assert_int_equal(n, 1);
    assert_string_equal(wl[0].site, "left lateral malleolus");
    assert_string_equal(wl[0].site_snomed, "719466008");
    assert_int_equal(wl[0].aetiology, FW_AET_DIABETIC_FOOT);
    /* the first visit entered was visit 3; visit 0's older date moved first_seen back */
    fw_visit v0;
    make_visit(0, "P-0001", "W1", &v0);
    assert_memory_equal(wl[0].first_seen, v0.taken_at, 10);
    free(wl);
    /* the same wound under another aetiology is refused */
    fw_visit v;
    make_visit(5, "P-0001", "W1", &v);
    make_wound("P-0001", "W1", FW_AET_VENOUS, &w);
    assert_int_equal(fw_store_add_visit(s, &v, &w, NULL, err, sizeof err), FW_STORE_EEXIST);
    fw_store_close(s);
    struct stat st;
    assert_int_equal(stat(path, &st), 0);
    assert_int_equal(st.st_mode & 0777, 0600);
}

static void test_mode_and_wal(void **state)
{
    (void)state;
    char path[128], wal[160], err[256];
    path_in(path, sizeof path, "mode.db");
    remove_db(path);
    mode_t old = umask(0);
    fw_store *s = NULL;
    int rc = fw_store_open(path, NULL, &s, err, sizeof err);
    umask(old);
    assert_int_equal(rc, 0);
    fw_visit v;
    fw_wound w;
    make_visit(1, "P-9", "W", &v);
    make_wound("P-9", "W", FW_AET_PRESSURE, &w);
    assert_int_equal(fw_store_add_visit(s, &v, &w, NULL, err, sizeof err), 0);
    struct stat st;
    assert_int_equal(stat(path, &st), 0);
    assert_int_equal(st.st_mode & 0777, 0600);
    snprintf(wal, sizeof wal, "%s-wal", path);
    assert_int_equal(stat(wal, &st), 0); /* WAL mode: the log exists while open */
    assert_int_equal(st.st_mode & 0777, 0600);
    fw_store_close(s);
    sqlite3 *db;
    assert_int_equal(sqlite3_open(path, &db), SQLITE_OK);
    sqlite3_stmt *q;
    assert_int_equal(sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &q, NULL), SQLITE_OK);
    assert_int_equal(sqlite3_step(q), SQLITE_ROW);
    assert_string_equal((const char *)sqlite3_column_text(q, 0), "wal");
    sqlite3_finalize(q);
    /* the foreign key holds in the file itself: a visit of no wound is refused by SQLite */
    sqlite3_exec(db, "PRAGMA foreign_keys = ON", NULL, NULL, NULL);
    int erc = sqlite3_exec(db,
                           "INSERT INTO visits (patient, wound, taken_at, area_mm2, volume_mm3,"
                           " max_depth_mm, mean_depth_mm, perimeter_mm, length_mm, width_mm,"
                           " margin_source) VALUES ('P-9', 'nowound', '2026-01-01', 1, 1, 1, 1, 1, 1, 1,"
                           " 'auto')",
                           NULL, NULL, NULL);
    assert_int_equal(erc & 0xff, SQLITE_CONSTRAINT);
    sqlite3_close(db);
}

/* ---- refusals that change nothing ------------------------------------------------------- */

static void expect_refused(const char *path, const fw_store_opts *o, const fw_visit *v,
                           const fw_wound *w, int code, const char *words)
{
    char *before = snapshot(path);
    fw_store *s = NULL;
    char err[256] = "";
    assert_int_equal(fw_store_open(path, o, &s, err, sizeof err), 0);
    int rc = fw_store_add_visit(s, v, w, NULL, err, sizeof err);
    fw_store_close(s);
    if (rc != code) {
        fail_msg("expected %d, got %d (%s)", code, rc, err);
    }
    if (strstr(err, words) == NULL || strchr(err, '\n') != NULL) {
        fail_msg("message '%s' does not say '%s' in one line", err, words);
    }
    char *after = snapshot(path);
    assert_string_equal(before, after);
    free(before);
    free(after);
}

static void test_bad_input_changes_nothing(void **state)
{
    (void)state;
    char path[128];
    path_in(path, sizeof path, "bad.db");
    fill_store(path, 6);
    fw_visit v;
    fw_wound w;
    make_visit(50, "P-7777", "W1", &v);
    expect_refused(path, NULL, &v, NULL, FW_STORE_ENOENT, "unknown patient 'P-7777'");
    make_visit(50, "P-0001", "W9", &v);
    expect_refused(path, NULL, &v, NULL, FW_STORE_ENOENT, "no wound 'W9'");
    /* the future: judged against a fixed clock (2026-03-01 12:00 UTC) */
    fw_store_opts o = {.now = 1772366400};
    make_visit(50, "P-0001", "W1", &v);
    snprintf(v.taken_at, sizeof v.taken_at, "2026-03-05");
    make_wound("P-0001", "W1", FW_AET_VENOUS, &w);
    expect_refused(path, &o, &v, &w, FW_STORE_EINVAL, "in the future");
    snprintf(v.taken_at, sizeof v.taken_at, "2026-02-30");
    expect_refused(path, NULL, &v, &w, FW_STORE_EINVAL, "real date");
    make_visit(50, "P-0001", "W1", &v);
    v.area_mm2 = NAN;
    expect_refused(path, NULL, &v, &w, FW_STORE_EINVAL, "area");
    make_visit(50, "P-0001", "W1", &v);
    v.volume_mm3 = -3;
    expect_refused(path, NULL, &v, &w, FW_STORE_EINVAL, "volume");
    make_visit(50, "P 1", "W1", &v);
    make_wound("P 1", "W1", FW_AET_VENOUS, &w);
    expect_refused(path, NULL, &v, &w, FW_STORE_EINVAL, "patient id");
    /* a new patient whose wound names another aetiology code */
    make_visit(50, "P-0003", "W1", &v);
    make_wound("P-0003", "W1", 17, &w);
    expect_refused(path, NULL, &v, &w, FW_STORE_EINVAL, "aetiology");
}

/* ---- a full disk: a VFS whose writes fail with SQLITE_FULL after the N-th ----------------- */

typedef struct full_file {
    sqlite3_file base;
    sqlite3_file *real;
} full_file;

static sqlite3_vfs g_full_vfs;
static long g_writes_left = -1; /* < 0: never fail */

#define REAL(f) (((full_file *)(f))->real)
static int ff_close(sqlite3_file *f)
{
    int rc = REAL(f)->pMethods->xClose(REAL(f));
    free(REAL(f));
    return rc;
}
static int ff_read(sqlite3_file *f, void *b, int n, sqlite3_int64 o) { return REAL(f)->pMethods->xRead(REAL(f), b, n, o); }
static int ff_write(sqlite3_file *f, const void *b, int n, sqlite3_int64 o)
{
    if (g_writes_left == 0) {
        return SQLITE_FULL;
    }
    if (g_writes_left > 0) {
        g_writes_left--;
    }
    return REAL(f)->pMethods->xWrite(REAL(f), b, n, o);
}
static int ff_truncate(sqlite3_file *f, sqlite3_int64 n) { return REAL(f)->pMethods->xTruncate(REAL(f), n); }
static int ff_sync(sqlite3_file *f, int fl) { return REAL(f)->pMethods->xSync(REAL(f), fl); }
static int ff_size(sqlite3_file *f, sqlite3_int64 *n) { return REAL(f)->pMethods->xFileSize(REAL(f), n); }
static int ff_lock(sqlite3_file *f, int l) { return REAL(f)->pMethods->xLock(REAL(f), l); }
static int ff_unlock(sqlite3_file *f, int l) { return REAL(f)->pMethods->xUnlock(REAL(f), l); }
static int ff_check(sqlite3_file *f, int *o) { return REAL(f)->pMethods->xCheckReservedLock(REAL(f), o); }
static int ff_fctl(sqlite3_file *f, int op, void *a) { return REAL(f)->pMethods->xFileControl(REAL(f), op, a); }
static int ff_sector(sqlite3_file *f) { return REAL(f)->pMethods->xSectorSize(REAL(f)); }
static int ff_dev(sqlite3_file *f) { return REAL(f)->pMethods->xDeviceCharacteristics(REAL(f)); }
static int ff_shmmap(sqlite3_file *f, int pg, int sz, int ext, void volatile **p)
{
    return REAL(f)->pMethods->xShmMap(REAL(f), pg, sz, ext, p);
}
static int ff_shmlock(sqlite3_file *f, int o, int n, int fl) { return REAL(f)->pMethods->xShmLock(REAL(f), o, n, fl); }
static void ff_shmbarrier(sqlite3_file *f) { REAL(f)->pMethods->xShmBarrier(REAL(f)); }
static int ff_shmunmap(sqlite3_file *f, int del) { return REAL(f)->pMethods->xShmUnmap(REAL(f), del); }
static int ff_fetch(sqlite3_file *f, sqlite3_int64 o, int n, void **p) { return REAL(f)->pMethods->xFetch(REAL(f), o, n, p); }
static int ff_unfetch(sqlite3_file *f, sqlite3_int64 o, void *p) { return REAL(f)->pMethods->xUnfetch(REAL(f), o, p); }

static const sqlite3_io_methods g_ff_methods = {
    3, ff_close, ff_read, ff_write, ff_truncate, ff_sync, ff_size, ff_lock, ff_unlock, ff_check,
    ff_fctl, ff_sector, ff_dev, ff_shmmap, ff_shmlock, ff_shmbarrier, ff_shmunmap, ff_fetch, ff_unfetch};

static int ff_open(sqlite3_vfs *vfs, const char *name, sqlite3_file *f, int flags, int *out)
{
    sqlite3_vfs *real = vfs->pAppData;
    full_file *ff = (full_file *)f;
    ff->base.pMethods = NULL;
    ff->real = calloc(1, (size_t)real->szOsFile);
    if (ff->real == NULL) {
        return SQLITE_NOMEM;
    }
    int rc = real->xOpen(real, name, ff->real, flags, out);
    if (rc != SQLITE_OK || ff->real->pMethods == NULL) {
        free(ff->real);
        return rc != SQLITE_OK ? rc : SQLITE_CANTOPEN;
    }
    if (ff->real->pMethods->iVersion < 3) {
        ff->real->pMethods->xClose(ff->real);
        free(ff->real);
        return SQLITE_CANTOPEN;
    }
    ff->base.pMethods = &g_ff_methods;
    return SQLITE_OK;
}

static void register_full_vfs(void)
{
    if (g_full_vfs.zName != NULL) {
        return;
    }
    sqlite3_vfs *real = sqlite3_vfs_find(NULL);
    g_full_vfs = *real;
    g_full_vfs.zName = "test-full";
    g_full_vfs.szOsFile = (int)sizeof(full_file);
    g_full_vfs.pAppData = real;
    g_full_vfs.xOpen = ff_open;
    g_full_vfs.pNext = NULL;
    assert_int_equal(sqlite3_vfs_register(&g_full_vfs, 0), SQLITE_OK);
}

static void test_disk_full(void **state)
{
    (void)state;
    register_full_vfs();
    char path[128];
    path_in(path, sizeof path, "full.db");
    fill_store(path, 4);
    fw_store_opts o = {.vfs = "test-full"};
    fw_visit v;
    fw_wound w;
    /* a new wound and patient: several pages; the disk fills after 0, 1, 2 ... writes */
    make_visit(40, "P-0042", "W1", &v);
    make_wound("P-0042", "W1", FW_AET_ARTERIAL, &w);
    int refused = 0;
    bool stored = false;
    for (long n = 0; n < 64 && !stored; n++) {
        char *before = snapshot(path);
        fw_store *s = NULL;
        char err[256] = "";
        g_writes_left = -1;
        assert_int_equal(fw_store_open(path, &o, &s, err, sizeof err), 0);
        g_writes_left = n;
        int rc = fw_store_add_visit(s, &v, &w, NULL, err, sizeof err);
        g_writes_left = -1;
        fw_store_close(s);
        char *after = snapshot(path);
        if (rc == 0) {
            /* enough room: then the visit is all there */
            assert_string_not_equal(before, after);
            free(before);
            free(after);
            stored = true;
            continue;
        }
        refused++;
        assert_int_equal(rc, FW_STORE_EFULL);
        if (strstr(err, "disk is full") == NULL) {
            fail_msg("message: %s", err);
        }
        assert_string_equal(before, after);
        free(before);
        free(after);
    }
    assert_true(refused >= 3 && stored);
    /* and the store still passes its check, with the visit once there was room */
    fw_store *s = NULL;
    char err[256];
    assert_int_equal(fw_store_open(path, NULL, &s, err, sizeof err), 0);
    assert_int_equal(fw_store_check(s, err, sizeof err), 0);
    fw_visit *list;
    int n;
    assert_int_equal(fw_store_visits(s, "P-0042", "W1", &list, &n, err, sizeof err), 0);
    assert_int_equal(n, 1);
    free(list);
    fw_store_close(s);
}

static void test_locked(void **state)
{
    (void)state;
    char path[128];
    path_in(path, sizeof path, "locked.db");
    fill_store(path, 3);
    sqlite3 *other;
    assert_int_equal(sqlite3_open(path, &other), SQLITE_OK);
    assert_int_equal(sqlite3_exec(other, "BEGIN EXCLUSIVE", NULL, NULL, NULL), SQLITE_OK);
    fw_visit v;
    make_visit(9, "P-0001", "W1", &v);
    fw_store_opts o = {.busy_timeout_ms = 30};
    char *before = snapshot(path);
    fw_store *s = NULL;
    char err[256];
    assert_int_equal(fw_store_open(path, &o, &s, err, sizeof err), 0);
    int rc = fw_store_add_visit(s, &v, NULL, NULL, err, sizeof err);
    assert_int_equal(rc, FW_STORE_EBUSY);
    assert_non_null(strstr(err, "locked by another program"));
    sqlite3_exec(other, "ROLLBACK", NULL, NULL, NULL);
    sqlite3_close(other);
    char *after = snapshot(path);
    assert_string_equal(before, after);
    /* once the other program lets go, the same visit goes in */
    assert_int_equal(fw_store_add_visit(s, &v, NULL, NULL, err, sizeof err), 0);
    fw_store_close(s);
    free(before);
    free(after);
}

static unsigned char *read_all(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long len = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *b = malloc((size_t)len + 1);
    assert_int_equal(fread(b, 1, (size_t)len, f), (size_t)len);
    fclose(f);
    *n = (size_t)len;
    return b;
}

static void test_corrupt(void **state)
{
    (void)state;
    char path[128], err[256];
    /* not a database at all */
    path_in(path, sizeof path, "garbage.db");
    remove_db(path);
    FILE *f = fopen(path, "wb");
    for (int i = 0; i < 8192; i++) {
        fputc((i * 131 + 7) & 0xff, f);
    }
    fclose(f);
    size_t n0, n1;
    unsigned char *b0 = read_all(path, &n0);
    fw_store *s = NULL;
    assert_int_equal(fw_store_open(path, NULL, &s, err, sizeof err), FW_STORE_ECORRUPT);
    assert_null(s);
    assert_non_null(strstr(err, "not a WoundScan store"));
    unsigned char *b1 = read_all(path, &n1);
    assert_int_equal(n0, n1);
    assert_memory_equal(b0, b1, n0);
    free(b0);
    free(b1);
    /* a real store with its visits' table pages overwritten (once checkpointed: the store
     * leaves its latest pages in the log) */
    path_in(path, sizeof path, "damaged.db");
    fill_store(path, 40);
    sqlite3 *cdb;
    assert_int_equal(sqlite3_open(path, &cdb), SQLITE_OK);
    assert_int_equal(sqlite3_exec(cdb, "PRAGMA wal_checkpoint(TRUNCATE)", NULL, NULL, NULL), SQLITE_OK);
    sqlite3_close(cdb);
    int fd = open(path, O_RDWR);
    assert_true(fd >= 0);
    struct stat st;
    fstat(fd, &st);
    unsigned char junk[4096];
    for (size_t i = 0; i < sizeof junk; i++) {
        junk[i] = (unsigned char)(i * 37 + 11);
    }
    /* every page after the schema's (4096-byte pages): the tables' and indexes' roots */
    for (off_t off = 4096; off + 4096 <= st.st_size; off += 4096) {
        assert_int_equal(pwrite(fd, junk, sizeof junk, off), (ssize_t)sizeof junk);
    }
    close(fd);
    b0 = read_all(path, &n0);
    int rc = fw_store_open(path, NULL, &s, err, sizeof err);
    assert_int_equal(rc, FW_STORE_ECORRUPT);
    assert_non_null(strstr(err, "damaged"));
    b1 = read_all(path, &n1);
    assert_int_equal(n0, n1);
    assert_memory_equal(b0, b1, n0);
    free(b0);
    free(b1);
}

/* the lines a store reports for the rows it skips */
typedef struct damage_log {
    int n;
    char last[512];
} damage_log;

static void log_damage(void *ctx, const char *line)
{
    damage_log *d = ctx;
    d->n++;
    snprintf(d->last, sizeof d->last, "%s", line);
}

/* A row this store could not have written (another program's, a damaged disk's: values
 * that break the schema's CHECK constraints, written with them off, or values of another
 * type that pass them) does not refuse the store: the store opens, the row is skipped by
 * every reader and reported in one line naming the patient, the visit (or wound) and the
 * column, the other visits read as stored, and nothing in the file changes. Before, a
 * CHECK-breaking row refused fw_store_open (integrity_check: every visit of every
 * patient unreadable) and any other damaged row refused its wound's whole list. Found
 * by tests/fuzz/fuzz_store: a date stored as the integer 0 was read back as "0" and
 * trended as 1970-01-01. */
static void test_damaged_rows_skipped_and_reported(void **state)
{
    (void)state;
    static const struct {
        const char *sql;   /* on P-0001's W1 (its first visit, id 1) */
        const char *names; /* what the report names */
        bool wound;        /* the wound's row: fw_store_wound refuses, the lists skip it */
    } table[] = {
        {"UPDATE visits SET taken_at = 0 WHERE id = 1", "its date", false},
        {"UPDATE visits SET taken_at = '2026-02-30' WHERE id = 1", "its date", false},
        {"UPDATE visits SET area_mm2 = 'x' WHERE id = 1", "its area", false},
        /* CHECK constraints off, as another program may write */
        {"PRAGMA ignore_check_constraints = 1; UPDATE visits SET volume_mm3 = -1 WHERE id = 1",
         "its volume", false},
        {"PRAGMA ignore_check_constraints = 1; UPDATE visits SET margin_source = 'x' WHERE id = 1",
         "its margin source", false},
        {"PRAGMA ignore_check_constraints = 1; UPDATE visits SET source = 'x' WHERE id = 1",
         "its source", false},
        {"UPDATE visits SET volume_sd = -1 WHERE id = 1", "its volume sd", false},
        {"UPDATE visits SET warnings = 2.5 WHERE id = 1", "its warning count", false},
        {"UPDATE visits SET record = zeroblob(2000) WHERE id = 1", "its record", false},
        {"UPDATE visits SET record = 'text' WHERE id = 1", "its record", false},
        {"UPDATE visits SET note = 'a' || char(0) || 'b' WHERE id = 1", "its note", false},
        {"UPDATE visits SET bed_area_mm2 = -3 WHERE id = 1", "its projected, bed area", false},
        {"UPDATE wounds SET first_seen = 'yesterday' WHERE patient = 'P-0001' AND id = 'W1'",
         "first-seen date", true},
        {"UPDATE wounds SET site = zeroblob(4) WHERE patient = 'P-0001' AND id = 'W1'", "its site", true},
        {"PRAGMA ignore_check_constraints = 1;"
         " UPDATE wounds SET aetiology = 'x' WHERE patient = 'P-0001' AND id = 'W1'", "its aetiology", true},
    };
    char path[128], err[256];
    path_in(path, sizeof path, "rows.db");
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++) {
        fill_store(path, 4); /* P-0001: visits 1 and 3 of W1; P-0002: visits 2 and 4 */
        fw_store *s = NULL;
        fw_visit w2v;
        fw_wound w2;
        make_visit(5, "P-0001", "W2", &w2v); /* and P-0001's W2: visit 5 */
        make_wound("P-0001", "W2", FW_AET_PRESSURE, &w2);
        assert_int_equal(fw_store_open(path, NULL, &s, err, sizeof err), 0);
        assert_int_equal(fw_store_add_visit(s, &w2v, &w2, NULL, err, sizeof err), 0);
        fw_store_close(s);
        sqlite3 *db;
        assert_int_equal(sqlite3_open(path, &db), SQLITE_OK);
        assert_int_equal(sqlite3_exec(db, table[i].sql, NULL, NULL, NULL), SQLITE_OK);
        sqlite3_close(db);
        char *before = snapshot(path);
        damage_log log = {0, ""};
        fw_store_opts o = {.damaged = log_damage, .damaged_ctx = &log};
        int orc = fw_store_open(path, &o, &s, err, sizeof err);
        if (orc != 0) {
            fail_msg("%s: the store does not open: %s", table[i].sql, err);
        }
        fw_visit *list = NULL;
        fw_wound *wl = NULL;
        int n = 0;
        if (!table[i].wound) {
            /* the visit is skipped and reported; the wound's other visit reads as stored */
            assert_int_equal(fw_store_visits(s, "P-0001", "W1", &list, &n, err, sizeof err), 0);
            assert_int_equal(n, 1);
            fw_visit v;
            make_visit(2, "P-0001", "W1", &v);
            assert_true(same_visit(&list[0], &v));
            free(list);
            if (log.n != 1 || strstr(log.last, table[i].names) == NULL || strstr(log.last, "visit 1 ") == NULL ||
                strstr(log.last, "patient 'P-0001'") == NULL || strstr(log.last, "wound 'W1'") == NULL ||
                strchr(log.last, '\n') != NULL) {
                fail_msg("%s: %d reports, the last \"%s\"", table[i].sql, log.n, log.last);
            }
            assert_int_equal(fw_store_damaged_rows(s), 1);
            /* both wounds listed */
            assert_int_equal(fw_store_wounds(s, "P-0001", &wl, &n, err, sizeof err), 0);
            assert_int_equal(n, 2);
            free(wl);
        } else {
            fw_wound w;
            assert_int_equal(fw_store_wound(s, "P-0001", "W1", &w, err, sizeof err), FW_STORE_ECORRUPT);
            if (strstr(err, table[i].names) == NULL) {
                fail_msg("%s: refused with \"%s\"", table[i].sql, err);
            }
            /* the list skips it and reports it; W2 reads as stored */
            assert_int_equal(fw_store_wounds(s, "P-0001", &wl, &n, err, sizeof err), 0);
            assert_int_equal(n, 1);
            assert_string_equal(wl[0].wound, "W2");
            free(wl);
            if (log.n != 1 || strstr(log.last, table[i].names) == NULL || strstr(log.last, "wound 'W1'") == NULL ||
                strstr(log.last, "patient 'P-0001'") == NULL) {
                fail_msg("%s: %d reports, the last \"%s\"", table[i].sql, log.n, log.last);
            }
        }
        assert_int_equal(fw_store_visits(s, "P-0001", "W2", &list, &n, err, sizeof err), 0);
        assert_int_equal(n, 1);
        assert_true(same_visit(&list[0], &w2v));
        free(list);
        /* the other patient's wound reads as stored */
        assert_int_equal(fw_store_visits(s, "P-0002", "W1", &list, &n, err, sizeof err), 0);
        assert_int_equal(n, 2);
        fw_visit v;
        make_visit(1, "P-0002", "W1", &v);
        assert_true(same_visit(&list[0], &v));
        free(list);
        /* the store still takes a visit, and its check passes */
        make_visit(6, "P-0002", "W1", &v);
        assert_int_equal(fw_store_add_visit(s, &v, NULL, NULL, err, sizeof err), 0);
        assert_int_equal(fw_store_check(s, err, sizeof err), 0);
        fw_store_close(s);
        /* nothing stored was deleted or rewritten: the file holds what it held, and the
         * new visit */
        char *after = snapshot(path);
        if (strncmp(before, after, strlen(before) - strlen("2\n")) != 0) {
            fail_msg("%s: the store changed:\n%s\n---\n%s", table[i].sql, before, after);
        }
        free(before);
        free(after);
    }
}

/* ---- the schema: migrations ---------------------------------------------------------------- */

static void make_fixture(const char *path, const char *sql)
{
    remove_db(path);
    sqlite3 *db;
    assert_int_equal(sqlite3_open(path, &db), SQLITE_OK);
    if (sqlite3_exec(db, sql, NULL, NULL, NULL) != SQLITE_OK) {
        fail_msg("fixture: %s", sqlite3_errmsg(db));
    }
    sqlite3_close(db);
}

/* user_version * 1000 + the number of schema objects */
static int schema_of(const char *path)
{
    sqlite3 *db;
    sqlite3_stmt *q;
    assert_int_equal(sqlite3_open_v2(path, &db, SQLITE_OPEN_READONLY, NULL), SQLITE_OK);
    assert_int_equal(sqlite3_prepare_v2(db, "SELECT (SELECT user_version FROM pragma_user_version),"
                                            " (SELECT count(*) FROM sqlite_master)", -1, &q, NULL),
                     SQLITE_OK);
    assert_int_equal(sqlite3_step(q), SQLITE_ROW);
    int v = sqlite3_column_int(q, 0) * 1000 + sqlite3_column_int(q, 1);
    sqlite3_finalize(q);
    sqlite3_close(db);
    return v;
}

static void test_migrations(void **state)
{
    (void)state;
    register_full_vfs();
    char path[128], err[256];
    path_in(path, sizeof path, "v0.db");
    /* a version-0 file (what an interrupted first start leaves: a database with no
     * tables), migrating under a disk that fills: nothing half-migrated is left */
    make_fixture(path, "PRAGMA user_version = 0; PRAGMA page_size = 4096; VACUUM");
    fw_store_opts o = {.vfs = "test-full"};
    fw_store *s = NULL;
    for (long n = 0; n < 3; n++) {
        g_writes_left = n;
        int rc = fw_store_open(path, &o, &s, err, sizeof err);
        g_writes_left = -1;
        assert_int_equal(rc, FW_STORE_EFULL);
        assert_null(s);
        assert_int_equal(schema_of(path), 0); /* still version 0 with no tables */
    }
    assert_int_equal(fw_store_open(path, NULL, &s, err, sizeof err), 0);
    assert_int_equal(fw_store_schema_version(s), FW_STORE_SCHEMA_VERSION);
    assert_int_equal(schema_of(path), FW_STORE_SCHEMA_VERSION * 1000 + 6); /* 3 tables, 3 indexes */
    fw_visit v;
    fw_wound w;
    make_visit(1, "P-1", "W", &v);
    make_wound("P-1", "W", FW_AET_SURGICAL, &w);
    assert_int_equal(fw_store_add_visit(s, &v, &w, NULL, err, sizeof err), 0);
    fw_store_close(s);
    /* an SQLite file of some other program: refused, untouched */
    path_in(path, sizeof path, "foreign.db");
    make_fixture(path, "CREATE TABLE visits (x); INSERT INTO visits VALUES (1)");
    size_t n0, n1;
    unsigned char *b0 = read_all(path, &n0);
    assert_int_equal(fw_store_open(path, NULL, &s, err, sizeof err), FW_STORE_ECORRUPT);
    assert_non_null(strstr(err, "not a WoundScan record store"));
    unsigned char *b1 = read_all(path, &n1);
    assert_true(n0 == n1 && memcmp(b0, b1, n0) == 0);
    free(b0);
    free(b1);
    /* a store from a newer WoundScan */
    path_in(path, sizeof path, "newer.db");
    char sql[128];
    snprintf(sql, sizeof sql, "PRAGMA application_id = %d; PRAGMA user_version = %d; CREATE TABLE t(x)",
             FW_STORE_APPLICATION_ID, FW_STORE_SCHEMA_VERSION + 1);
    make_fixture(path, sql);
    assert_int_equal(fw_store_open(path, NULL, &s, err, sizeof err), FW_STORE_EVERSION);
    assert_non_null(strstr(err, "newer WoundScan"));
}

/* A store of schema 1 (the first release's: made here by taking schema 2's one addition
 * away again, DROP COLUMN, and setting its version back) with visits whose records are
 * pde_record version 1: opening it migrates to the current schema, every visit reads
 * back as it was, as a scan, its record still decodes, and template visits can then be
 * added beside them. */
static void test_schema_1_store_migrates_keeping_every_visit(void **state)
{
    (void)state;
    char path[128], err[256];
    path_in(path, sizeof path, "v1.db");
    fill_store(path, 6);
    fw_store *s = NULL;
    assert_int_equal(fw_store_open(path, NULL, &s, err, sizeof err), 0);
    /* one visit with a real version-1 record */
    pde_record rec;
    memset(&rec, 0, sizeof rec);
    rec.captured_at = 1797238200;
    rec.present = 1u << PDE_REC_AREA;
    rec.value[PDE_REC_AREA] = (pde_real)123.5;
    fw_visit v;
    make_visit(7, "P-0001", "W1", &v);
    assert_int_equal(pde_record_encode(&rec, v.record, sizeof v.record, &v.record_bytes), 0);
    assert_int_equal(v.record[4], PDE_RECORD_VERSION_1);
    assert_int_equal(fw_store_add_visit(s, &v, NULL, NULL, err, sizeof err), 0);
    fw_visit *before = NULL, *after = NULL;
    int nb = 0, na = 0;
    assert_int_equal(fw_store_visits(s, "P-0001", "W1", &before, &nb, err, sizeof err), 0);
    fw_store_close(s);
    sqlite3 *db;
    assert_int_equal(sqlite3_open(path, &db), SQLITE_OK);
    assert_int_equal(sqlite3_exec(db, "ALTER TABLE visits DROP COLUMN source; PRAGMA user_version = 1",
                                  NULL, NULL, NULL), SQLITE_OK);
    sqlite3_close(db);
    assert_int_equal(schema_of(path), 1000 + 6);
    assert_int_equal(fw_store_open(path, NULL, &s, err, sizeof err), 0);
    assert_int_equal(fw_store_schema_version(s), FW_STORE_SCHEMA_VERSION);
    assert_int_equal(fw_store_visits(s, "P-0001", "W1", &after, &na, err, sizeof err), 0);
    assert_int_equal(na, nb);
    assert_int_equal(na, 4);
    for (int i = 0; i < na; i++) {
        assert_false(after[i].from_template);
        assert_memory_equal(&after[i], &before[i], sizeof after[i]);
    }
    int found = 0;
    for (int i = 0; i < na; i++) {
        pde_record d;
        if (after[i].record_bytes > 0 &&
            pde_record_decode(after[i].record, after[i].record_bytes, &d, NULL, 0, NULL) == 0) {
            assert_int_equal(d.version, 1);
            assert_true(d.value[PDE_REC_AREA] == (pde_real)123.5);
            found++;
        }
    }
    assert_int_equal(found, 1);
    free(before);
    free(after);
    make_visit(9, "P-0001", "W1", &v);
    v.from_template = true;
    assert_int_equal(fw_store_add_visit(s, &v, NULL, NULL, err, sizeof err), 0);
    assert_int_equal(fw_store_visits(s, "P-0001", "W1", &after, &na, err, sizeof err), 0);
    assert_int_equal(na, 5);
    int templates = 0;
    for (int i = 0; i < na; i++) {
        templates += after[i].from_template;
    }
    assert_int_equal(templates, 1);
    free(after);
    fw_store_close(s);
    /* the column refuses what is neither */
    assert_int_equal(sqlite3_open(path, &db), SQLITE_OK);
    assert_int_not_equal(sqlite3_exec(db, "UPDATE visits SET source = 'guess'", NULL, NULL, NULL),
                         SQLITE_OK);
    sqlite3_close(db);
}

/* ---- the crash test ------------------------------------------------------------------------- */

/* the writer: visits first..; every third opens a new wound (patient, wound and visit in
 * the one transaction); each index goes down the pipe after COMMIT returned */
static void writer(const char *path, int first, int fd)
{
    fw_store *s = NULL;
    char err[256];
    if (fw_store_open(path, NULL, &s, err, sizeof err) != 0) {
        _exit(3);
    }
    int32_t ready = -1;
    if (write(fd, &ready, sizeof ready) != (ssize_t)sizeof ready) {
        _exit(5);
    }
    for (int i = first;; i++) {
        char pat[32], wnd[32];
        snprintf(pat, sizeof pat, "P-%d", i / 6);
        snprintf(wnd, sizeof wnd, "W-%d", i / 3);
        fw_visit v;
        fw_wound w;
        make_visit(i, pat, wnd, &v);
        make_wound(pat, wnd, FW_AET_VENOUS, &w);
        if (fw_store_add_visit(s, &v, &w, NULL, err, sizeof err) != 0) {
            _exit(4);
        }
        int32_t k = i;
        if (write(fd, &k, sizeof k) != (ssize_t)sizeof k) {
            _exit(5);
        }
    }
}

static void test_kill_writer(void **state)
{
    (void)state;
    const char *env = getenv("STORE_KILLS");
    if (env != NULL && strcmp(env, "0") == 0) {
        /* make valgrind-quick: the kills come within 40 ms, before a writer under
         * memcheck has committed anything */
        skip();
    }
    int kills = env != NULL && atoi(env) > 0 ? atoi(env) : 30;
    char path[128], err[256];
    path_in(path, sizeof path, "kill.db");
    remove_db(path);
    unsigned seed = 12345;
    int stored = 0, reported = 0, early = 0, inside = 0;
    uint8_t *have = calloc(1u << 20, 1);
    for (int k = 0; k < kills; k++) {
        int p[2];
        assert_int_equal(pipe(p), 0);
        pid_t pid = fork();
        assert_true(pid >= 0);
        if (pid == 0) {
            close(p[0]);
            writer(path, stored, p[1]);
        }
        close(p[1]);
        seed = seed * 1103515245u + 12345u;
        /* even kills: 0..30 ms after the fork (in the open, the first start's migration
         * or the first commits); odd kills: 0..40 ms after the writer said it is open (in
         * a commit or between) */
        int32_t i;
        if (k % 2) {
            assert_int_equal(read(p[0], &i, sizeof i), (ssize_t)sizeof i);
            assert_int_equal(i, -1);
        }
        struct timespec ts = {0, (long)((seed >> 8) % (k % 2 ? 40000u : 30000u)) * 1000L};
        nanosleep(&ts, NULL);
        kill(pid, SIGKILL);
        int status;
        waitpid(pid, &status, 0);
        if (!WIFSIGNALED(status)) {
            fail_msg("writer exited with %d before the kill", WEXITSTATUS(status));
        }
        int got = 0;
        while (read(p[0], &i, sizeof i) == (ssize_t)sizeof i) {
            if (i == -1) {
                continue; /* open */
            }
            assert_true(i >= stored && i < (1 << 20));
            have[i] = 1;
            got++;
        }
        close(p[0]);
        reported += got;
        early += got == 0;
        /* the check: integrity, every reported visit complete, nothing half */
        fw_store *s = NULL;
        if (fw_store_open(path, NULL, &s, err, sizeof err) != 0) {
            fail_msg("kill %d: the store does not open: %s", k, err);
        }
        assert_int_equal(fw_store_check(s, err, sizeof err), 0);
        sqlite3 *db = NULL;
        assert_int_equal(sqlite3_open_v2(path, &db, SQLITE_OPEN_READONLY, NULL), SQLITE_OK);
        sqlite3_stmt *q;
        sqlite3_prepare_v2(db,
                           "SELECT (SELECT count(*) FROM visits),"
                           " (SELECT count(*) FROM wounds w WHERE NOT EXISTS (SELECT 1 FROM visits v"
                           "   WHERE v.patient = w.patient AND v.wound = w.id)),"
                           " (SELECT count(*) FROM patients p WHERE NOT EXISTS (SELECT 1 FROM wounds w"
                           "   WHERE w.patient = p.id))",
                           -1, &q, NULL);
        assert_int_equal(sqlite3_step(q), SQLITE_ROW);
        int nvis = sqlite3_column_int(q, 0), lonely_w = sqlite3_column_int(q, 1),
            lonely_p = sqlite3_column_int(q, 2);
        sqlite3_finalize(q);
        sqlite3_close(db);
        if (lonely_w != 0 || lonely_p != 0) {
            fail_msg("kill %d: half a visit: %d wounds and %d patients with nothing under them", k,
                     lonely_w, lonely_p);
        }
        /* every reported visit, and at most one more (committed, killed before reporting) */
        if (nvis < stored + got || nvis > stored + got + 1) {
            fail_msg("kill %d: %d visits stored, %d reported in all", k, nvis, stored + got);
        }
        for (int j = stored; j < nvis; j++) {
            char pat[32], wnd[32];
            snprintf(pat, sizeof pat, "P-%d", j / 6);
            snprintf(wnd, sizeof wnd, "W-%d", j / 3);
            fw_visit *list;
            int n;
            assert_int_equal(fw_store_visits(s, pat, wnd, &list, &n, err, sizeof err), 0);
            fw_visit want;
            make_visit(j, pat, wnd, &want);
            bool found = false;
            for (int m = 0; m < n; m++) {
                found = found || same_visit(&list[m], &want);
            }
            free(list);
            if (!found) {
                fail_msg("kill %d: visit %d (%s) is %s", k, j, have[j] ? "reported" : "stored",
                         "missing or incomplete");
            }
        }
        fw_store_close(s);
        inside += nvis == stored + got + 1;
        stored = nvis;
    }
    free(have);
    print_message("crash test: %d kills, %d visits committed and reported, %d stored; %d kills with "
                  "no visit reported, %d inside a commit (stored, not yet reported)\n", kills, reported,
                  stored, early, inside);
    assert_true(reported > 0);
}

static int setup(void **state)
{
    (void)state;
    snprintf(g_dir, sizeof g_dir, "/tmp/test_store.XXXXXX");
    return mkdtemp(g_dir) != NULL ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
    return system(cmd) == 0 ? 0 : -1;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_roundtrip_sorted),
        cmocka_unit_test(test_mode_and_wal),
        cmocka_unit_test(test_bad_input_changes_nothing),
        cmocka_unit_test(test_disk_full),
        cmocka_unit_test(test_locked),
        cmocka_unit_test(test_corrupt),
        cmocka_unit_test(test_damaged_rows_skipped_and_reported),
        cmocka_unit_test(test_migrations),
        cmocka_unit_test(test_schema_1_store_migrates_keeping_every_visit),
        cmocka_unit_test(test_kill_writer),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
