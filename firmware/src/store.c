/*
 * The record store over SQLite (fw/store.h, docs/records.md).
 */
#include "fw/status.h"
#include "fw/store.h"

#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <sqlite3.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

struct fw_store {
    sqlite3 *db;
    int64_t now;
    char path[FW_STORE_PATH_MAX];
    void (*damaged)(void *ctx, const char *line);
    void *damaged_ctx;
    int damaged_rows;
};

static const char *const g_aet[FW_AET_COUNT] = {"venous",   "diabetic-foot", "pressure",
                                                "arterial", "surgical",      "other"};

const char *fw_aetiology_name(int a)
{
    return a >= 0 && a < FW_AET_COUNT ? g_aet[a] : NULL;
}

int fw_aetiology_parse(const char *s)
{
    for (int i = 0; s != NULL && i < FW_AET_COUNT; i++) {
        if (strcmp(s, g_aet[i]) == 0) {
            return i;
        }
    }
    return -1;
}

/* ---- dates ------------------------------------------------------------------------------ */

/* days from civil (H. Hinnant's algorithm, proleptic Gregorian) */
static int64_t days_from_civil(int64_t y, int m, int d)
{
    y -= m <= 2;
    int64_t era = (y >= 0 ? y : y - 399) / 400;
    int64_t yoe = y - era * 400;
    int64_t doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
    int64_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    return era * 146097 + doe - 719468;
}

void fw_date_format(int64_t z, char *buf)
{
    z += 719468;
    int64_t era = (z >= 0 ? z : z - 146096) / 146097;
    int64_t doe = z - era * 146097;
    int64_t yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
    int64_t y = yoe + era * 400;
    int64_t doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    int64_t mp = (5 * doy + 2) / 153;
    int d = (int)(doy - (153 * mp + 2) / 5 + 1);
    int m = (int)(mp < 10 ? mp + 3 : mp - 9);
    y += m <= 2;
    snprintf(buf, 11, "%04d-%02d-%02d", (int)y, m, d);
}

int fw_date_parse(const char *s, int64_t *days)
{
    if (s == NULL || strlen(s) < 10) {
        return FW_EINVAL;
    }
    for (int i = 0; i < 10; i++) {
        bool dash = i == 4 || i == 7;
        if (dash ? s[i] != '-' : !isdigit((unsigned char)s[i])) {
            return FW_EINVAL;
        }
    }
    if (s[10] != '\0' && s[10] != 'T' && s[10] != ' ') {
        return FW_EINVAL;
    }
    int y = atoi(s), m = atoi(s + 5), d = atoi(s + 8);
    static const int mdays[12] = {31, 29, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
    bool leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
    if (y < 1900 || m < 1 || m > 12 || d < 1 || d > mdays[m - 1] || (m == 2 && d == 29 && !leap)) {
        return FW_EINVAL;
    }
    *days = days_from_civil(y, m, d);
    return 0;
}

/* "YYYY-MM-DD" or "YYYY-MM-DDTHH:MM:SSZ" (the capture format's form) */
static bool valid_taken_at(const char *s, int64_t *days)
{
    if (fw_date_parse(s, days) != 0) {
        return false;
    }
    size_t n = strlen(s);
    if (n == 10) {
        return true;
    }
    if (n < 19 || n > 31) {
        return false;
    }
    int hh, mm, ss;
    char tail[16] = "";
    if (sscanf(s + 11, "%2d:%2d:%2d%15s", &hh, &mm, &ss, tail) < 3) {
        return false;
    }
    return s[13] == ':' && s[16] == ':' && hh >= 0 && hh < 24 && mm >= 0 && mm < 60 && ss >= 0 &&
           ss < 61;
}

/* ---- errors ----------------------------------------------------------------------------- */

static int set_err(char *err, size_t errlen, int code, const char *fmt, ...)
{
    if (err != NULL && errlen > 0) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, errlen, fmt, ap);
        va_end(ap);
        for (char *p = err; *p; p++) {
            if (*p == '\n') {
                *p = ' ';
            }
        }
    }
    return code;
}

/* A SQLite failure as a store code and one line. */
static int sql_err(sqlite3 *db, int rc, const char *what, char *err, size_t errlen)
{
    int prim = rc & 0xff;
    const char *msg = db != NULL ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
    switch (prim) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
        return set_err(err, errlen, FW_STORE_EBUSY,
                       "%s: the record store is locked by another program; nothing was stored, try again",
                       what);
    case SQLITE_FULL:
        return set_err(err, errlen, FW_STORE_EFULL,
                       "%s: the disk is full; nothing was stored (free some space)", what);
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
        return set_err(err, errlen, FW_STORE_ECORRUPT,
                       "%s: the record store is damaged or not a WoundScan store (%s)", what, msg);
    case SQLITE_NOMEM:
        return set_err(err, errlen, FW_STORE_ENOMEM, "%s: out of memory", what);
    case SQLITE_CANTOPEN:
        return set_err(err, errlen, FW_STORE_EIO, "%s: cannot open the record store (%s)", what,
                       msg);
    default:
        return set_err(err, errlen, FW_STORE_EIO, "%s: record store error: %s", what, msg);
    }
}

static int exec(sqlite3 *db, const char *sql, const char *what, char *err, size_t errlen)
{
    int rc = sqlite3_exec(db, sql, NULL, NULL, NULL);
    return rc == SQLITE_OK ? 0 : sql_err(db, rc, what, err, errlen);
}

static void rollback(sqlite3 *db)
{
    if (!sqlite3_get_autocommit(db)) {
        sqlite3_exec(db, "ROLLBACK", NULL, NULL, NULL);
    }
}

/* One integer from a statement with no parameters; -1 on failure (rc in *rcp). */
static int64_t query_int(sqlite3 *db, const char *sql, int *rcp)
{
    sqlite3_stmt *st = NULL;
    int rc = sqlite3_prepare_v2(db, sql, -1, &st, NULL);
    int64_t v = -1;
    if (rc == SQLITE_OK) {
        rc = sqlite3_step(st);
        if (rc == SQLITE_ROW) {
            v = sqlite3_column_int64(st, 0);
            rc = SQLITE_OK;
        }
    }
    sqlite3_finalize(st);
    *rcp = rc;
    return v;
}

/* ---- schema and migrations ---------------------------------------------------------------- */

/* g_migrations[v] takes a store from schema version v to v + 1. A version's script is
 * never edited once released: a change is a new script. Version 0 is a new, empty file. */
static const char *const g_migrations[FW_STORE_SCHEMA_VERSION] = {
    /* 0 -> 1 */
    "CREATE TABLE patients ("
    "  id TEXT PRIMARY KEY NOT NULL,"
    "  external_id TEXT,"
    "  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now'))"
    ");"
    "CREATE TABLE wounds ("
    "  patient TEXT NOT NULL REFERENCES patients(id),"
    "  id TEXT NOT NULL,"
    "  site TEXT NOT NULL DEFAULT '',"
    "  site_snomed TEXT,"
    "  aetiology TEXT NOT NULL CHECK (aetiology IN ('venous', 'diabetic-foot', 'pressure',"
    "                                 'arterial', 'surgical', 'other')),"
    "  first_seen TEXT NOT NULL,"
    "  PRIMARY KEY (patient, id)"
    ");"
    "CREATE TABLE visits ("
    "  id INTEGER PRIMARY KEY,"
    "  patient TEXT NOT NULL,"
    "  wound TEXT NOT NULL,"
    "  taken_at TEXT NOT NULL,"
    "  area_mm2 REAL NOT NULL CHECK (area_mm2 >= 0),"
    "  volume_mm3 REAL NOT NULL CHECK (volume_mm3 >= 0),"
    "  max_depth_mm REAL NOT NULL,"
    "  mean_depth_mm REAL NOT NULL,"
    "  perimeter_mm REAL NOT NULL,"
    "  length_mm REAL NOT NULL,"
    "  width_mm REAL NOT NULL,"
    "  area_sd REAL, volume_sd REAL, max_depth_sd REAL, perimeter_sd REAL,"
    "  length_sd REAL, width_sd REAL,"
    "  projected_area_mm2 REAL, bed_area_mm2 REAL, raised_volume_mm3 REAL,"
    "  margin_source TEXT NOT NULL CHECK (margin_source IN ('outline', 'auto')),"
    "  valid_fraction REAL,"
    "  valid_fraction_in_margin REAL,"
    "  warnings INTEGER NOT NULL DEFAULT 0,"
    "  record BLOB,"
    "  capture_path TEXT,"
    "  note TEXT,"
    "  calibration_id TEXT,"
    "  FOREIGN KEY (patient, wound) REFERENCES wounds(patient, id)"
    ");"
    "CREATE INDEX visits_by_wound ON visits(patient, wound, taken_at);",
    /* 1 -> 2: the visit's source (issue 16): a scan, or a PDE template built from manual
     * measurements (woundscan visit --manual). Every visit stored before was a scan;
     * nothing else changes (record blobs of version 1 still decode). */
    "ALTER TABLE visits ADD COLUMN source TEXT NOT NULL DEFAULT 'scan'"
    "  CHECK (source IN ('scan', 'template'));",
};

/* Brings the store to FW_STORE_SCHEMA_VERSION (one transaction). */
static int migrate(fw_store *s, char *err, size_t errlen)
{
    int rc;
    int64_t ver = query_int(s->db, "PRAGMA user_version", &rc);
    if (rc != SQLITE_OK) {
        return sql_err(s->db, rc, s->path, err, errlen);
    }
    int64_t app = query_int(s->db, "PRAGMA application_id", &rc);
    if (rc != SQLITE_OK) {
        return sql_err(s->db, rc, s->path, err, errlen);
    }
    if (ver > FW_STORE_SCHEMA_VERSION && app == FW_STORE_APPLICATION_ID) {
        return set_err(err, errlen, FW_STORE_EVERSION,
                       "%s: written by a newer WoundScan (schema %lld; this one reads up to %d)",
                       s->path, (long long)ver, FW_STORE_SCHEMA_VERSION);
    }
    if (ver == FW_STORE_SCHEMA_VERSION && app == FW_STORE_APPLICATION_ID) {
        return 0;
    }
    int r = exec(s->db, "BEGIN IMMEDIATE", s->path, err, errlen);
    if (r != 0) {
        return r;
    }
    /* read again under the write lock: another process may have migrated meanwhile */
    ver = query_int(s->db, "PRAGMA user_version", &rc);
    app = rc == SQLITE_OK ? query_int(s->db, "PRAGMA application_id", &rc) : -1;
    int64_t tables =
        rc == SQLITE_OK ? query_int(s->db, "SELECT count(*) FROM sqlite_master", &rc) : -1;
    if (rc != SQLITE_OK) {
        r = sql_err(s->db, rc, s->path, err, errlen);
    } else if (app != FW_STORE_APPLICATION_ID && !(app == 0 && ver == 0 && tables == 0)) {
        r = set_err(err, errlen, FW_STORE_ECORRUPT,
                    "%s: an SQLite file, but not a WoundScan record store", s->path);
    } else if (ver > FW_STORE_SCHEMA_VERSION) {
        r = set_err(err, errlen, FW_STORE_EVERSION, "%s: written by a newer WoundScan (schema %lld)",
                    s->path, (long long)ver);
    }
    for (int64_t v = ver; r == 0 && v < FW_STORE_SCHEMA_VERSION; v++) {
        r = exec(s->db, g_migrations[v], s->path, err, errlen);
    }
    if (r == 0) {
        char sql[128];
        snprintf(sql, sizeof sql, "PRAGMA application_id = %d; PRAGMA user_version = %d",
                 FW_STORE_APPLICATION_ID, FW_STORE_SCHEMA_VERSION);
        r = exec(s->db, sql, s->path, err, errlen);
    }
    if (r == 0) {
        r = exec(s->db, "COMMIT", s->path, err, errlen);
    }
    if (r != 0) {
        rollback(s->db);
    }
    return r;
}

/* Before anything is written: a file that is not a database, another program's SQLite
 * file or a newer WoundScan's store is refused untouched. */
static int check_identity(fw_store *s, char *err, size_t errlen)
{
    int rc;
    int64_t app = query_int(s->db, "PRAGMA application_id", &rc);
    int64_t ver = rc == SQLITE_OK ? query_int(s->db, "PRAGMA user_version", &rc) : -1;
    int64_t tables = rc == SQLITE_OK ? query_int(s->db, "SELECT count(*) FROM sqlite_master", &rc) : -1;
    if (rc != SQLITE_OK) {
        return sql_err(s->db, rc, s->path, err, errlen);
    }
    if (app != FW_STORE_APPLICATION_ID && !(app == 0 && ver == 0 && tables == 0)) {
        return set_err(err, errlen, FW_STORE_ECORRUPT,
                       "%s: an SQLite file, but not a WoundScan record store", s->path);
    }
    if (ver > FW_STORE_SCHEMA_VERSION) {
        return set_err(err, errlen, FW_STORE_EVERSION,
                       "%s: written by a newer WoundScan (schema %lld; this one reads up to %d)",
                       s->path, (long long)ver, FW_STORE_SCHEMA_VERSION);
    }
    return 0;
}

int fw_store_open(const char *path, const fw_store_opts *opts, fw_store **out, char *err,
                  size_t errlen)
{
    *out = NULL;
    if (path == NULL || path[0] == '\0' || strlen(path) >= FW_STORE_PATH_MAX) {
        return set_err(err, errlen, FW_STORE_EINVAL, "name a record store file");
    }
    fw_store_opts o = {0};
    if (opts != NULL) {
        o = *opts;
    }
    fw_store *s = calloc(1, sizeof *s);
    if (s == NULL) {
        return set_err(err, errlen, FW_STORE_ENOMEM, "out of memory");
    }
    snprintf(s->path, sizeof s->path, "%s", path);
    s->now = o.now != 0 ? o.now : (int64_t)time(NULL);
    s->damaged = o.damaged;
    s->damaged_ctx = o.damaged_ctx;
    /* a new store is private to the device's user from its first byte (the -wal and
     * -shm files take the database file's mode) */
    int fd = open(path, O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd >= 0) {
        close(fd);
    } else if (errno != EEXIST) {
        int e = errno;
        free(s);
        return set_err(err, errlen, FW_STORE_EIO, "%s: %s", path, strerror(e));
    }
    int rc = sqlite3_open_v2(path, &s->db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX, o.vfs);
    int r = 0;
    if (rc != SQLITE_OK) {
        r = sql_err(s->db, rc, path, err, errlen);
    }
    if (r == 0) {
        sqlite3_extended_result_codes(s->db, 1);
        sqlite3_busy_timeout(s->db, o.busy_timeout_ms == 0 ? 250 : o.busy_timeout_ms < 0 ? 0 : o.busy_timeout_ms);
        r = check_identity(s, err, errlen);
    }
    if (r == 0) {
        /* the journal mode changes the file's header: only once it is known to be ours
         * (or new and empty) */
        sqlite3_stmt *st = NULL;
        rc = sqlite3_prepare_v2(s->db, "PRAGMA journal_mode = WAL", -1, &st, NULL);
        if (rc == SQLITE_OK) {
            rc = sqlite3_step(st);
            if (rc == SQLITE_ROW) {
                const char *mode = (const char *)sqlite3_column_text(st, 0);
                rc = mode != NULL && strcmp(mode, "wal") == 0 ? SQLITE_OK : SQLITE_CANTOPEN;
            }
        }
        sqlite3_finalize(st);
        if (rc != SQLITE_OK) {
            r = sql_err(s->db, rc, path, err, errlen);
        }
    }
    if (r == 0) {
        r = exec(s->db, "PRAGMA synchronous = FULL; PRAGMA foreign_keys = ON;"
                 " PRAGMA wal_autocheckpoint = 200", path, err, errlen);
    }
    if (r == 0) {
        /* a visit costs one fsync (its commit): the log is not checkpointed and removed
         * at every close (two more), but as it grows past 200 pages (800 KiB, which an
         * open reads back in about a millisecond) */
        int one = 1;
        sqlite3_db_config(s->db, SQLITE_DBCONFIG_NO_CKPT_ON_CLOSE, 1, NULL);
        sqlite3_file_control(s->db, "main", SQLITE_FCNTL_PERSIST_WAL, &one);
    }
    if (r == 0) {
        r = migrate(s, err, errlen);
    }
    if (r == 0) {
        r = fw_store_check(s, err, errlen);
    }
    if (r != 0) {
        fw_store_close(s);
        return r;
    }
    *out = s;
    return 0;
}

void fw_store_close(fw_store *s)
{
    if (s != NULL) {
        sqlite3_close(s->db);
        free(s);
    }
}

int fw_store_schema_version(fw_store *s)
{
    int rc;
    return (int)query_int(s->db, "PRAGMA user_version", &rc);
}

/* a line of integrity_check about one row's value, not the file's structure: a row that
 * breaks a NOT NULL constraint (CHECK constraints are not checked: below) */
static bool row_level(const char *line)
{
    return strncmp(line, "NULL value in ", 14) == 0;
}

int fw_store_check(fw_store *s, char *err, size_t errlen)
{
    /* the rows' values are the readers' to judge (they skip and report a row this store
     * could not have written); CHECK constraints off for the check only */
    int r = exec(s->db, "PRAGMA ignore_check_constraints = 1", s->path, err, errlen);
    if (r != 0) {
        return r;
    }
    sqlite3_stmt *st = NULL;
    int rc = sqlite3_prepare_v2(s->db, "PRAGMA integrity_check", -1, &st, NULL);
    if (rc != SQLITE_OK) {
        r = sql_err(s->db, rc, s->path, err, errlen);
    }
    while (r == 0 && (rc = sqlite3_step(st)) == SQLITE_ROW) {
        const char *t = (const char *)sqlite3_column_text(st, 0);
        if (t == NULL || (strcmp(t, "ok") != 0 && !row_level(t))) {
            r = set_err(err, errlen, FW_STORE_ECORRUPT, "%s: the record store is damaged (%s)",
                        s->path, t != NULL ? t : "?");
        }
    }
    if (r == 0 && rc != SQLITE_DONE) {
        r = sql_err(s->db, rc, s->path, err, errlen);
    }
    sqlite3_finalize(st);
    int back = exec(s->db, "PRAGMA ignore_check_constraints = 0", s->path, r == 0 ? err : NULL,
                    r == 0 ? errlen : 0);
    return r != 0 ? r : back;
}

int fw_store_damaged_rows(const fw_store *s)
{
    return s->damaged_rows;
}

/* A row a reader skips: counted and reported (opts.damaged) as one line. */
__attribute__((format(printf, 2, 3))) static void report_damaged(fw_store *s, const char *fmt, ...)
{
    s->damaged_rows++;
    if (s->damaged == NULL) {
        return;
    }
    char line[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(line, sizeof line, fmt, ap);
    va_end(ap);
    for (char *p = line; *p; p++) {
        if (*p == '\n' || *p == '\r') {
            *p = ' ';
        }
    }
    s->damaged(s->damaged_ctx, line);
}

/* ---- ids and text ------------------------------------------------------------------------- */

static bool valid_id(const char *id)
{
    size_t n = id != NULL ? strlen(id) : 0;
    if (n == 0 || n >= FW_STORE_ID_MAX) {
        return false;
    }
    for (size_t i = 0; i < n; i++) {
        unsigned char c = (unsigned char)id[i];
        if (c <= ' ' || c == 0x7f || c == '"' || c == '\\') {
            return false;
        }
    }
    return true;
}

static void bind_text(sqlite3_stmt *st, int i, const char *t)
{
    if (t != NULL && t[0] != '\0') {
        sqlite3_bind_text(st, i, t, -1, SQLITE_TRANSIENT);
    } else {
        sqlite3_bind_null(st, i);
    }
}

static void bind_num(sqlite3_stmt *st, int i, double v)
{
    if (isfinite(v) && v >= 0) {
        sqlite3_bind_double(st, i, v);
    } else {
        sqlite3_bind_null(st, i);
    }
}

static void col_text(sqlite3_stmt *st, int i, char *dst, size_t len)
{
    const char *t = (const char *)sqlite3_column_text(st, i);
    snprintf(dst, len, "%s", t != NULL ? t : "");
}

static double col_num(sqlite3_stmt *st, int i)
{
    return sqlite3_column_type(st, i) == SQLITE_NULL ? NAN : sqlite3_column_double(st, i);
}

/* ---- what a read-back row may hold: what this store writes ---------------------------------
 * Another program, or a damaged disk, can leave any value of any type in a column that
 * passes SQLite's own checks; a row that this store could not have written is refused as
 * damaged (before any value is converted: sqlite3_column_type is only meaningful then). */

/* a measurement (required) or an optional figure (NULL: unknown): a finite number >= 0 */
static bool col_figure_ok(sqlite3_stmt *st, int i, bool optional)
{
    int t = sqlite3_column_type(st, i);
    if (t == SQLITE_NULL) {
        return optional;
    }
    double v = sqlite3_column_double(st, i);
    return (t == SQLITE_INTEGER || t == SQLITE_FLOAT) && isfinite(v) && v >= 0;
}

/* text that fits cap bytes with its NUL and holds no NUL (NULL: allowed when optional) */
static bool col_text_ok(sqlite3_stmt *st, int i, size_t cap, bool optional)
{
    int t = sqlite3_column_type(st, i);
    if (t == SQLITE_NULL) {
        return optional;
    }
    if (t != SQLITE_TEXT) {
        return false;
    }
    const char *txt = (const char *)sqlite3_column_text(st, i);
    size_t n = (size_t)sqlite3_column_bytes(st, i);
    return txt != NULL && n < cap && strlen(txt) == n;
}

/* 1 found, 0 not, < 0 error */
static int exists(fw_store *s, const char *sql, const char *a, const char *b, char *err,
                  size_t errlen)
{
    sqlite3_stmt *st = NULL;
    int rc = sqlite3_prepare_v2(s->db, sql, -1, &st, NULL);
    if (rc != SQLITE_OK) {
        return sql_err(s->db, rc, s->path, err, errlen);
    }
    sqlite3_bind_text(st, 1, a, -1, SQLITE_TRANSIENT);
    if (b != NULL) {
        sqlite3_bind_text(st, 2, b, -1, SQLITE_TRANSIENT);
    }
    rc = sqlite3_step(st);
    sqlite3_finalize(st);
    if (rc == SQLITE_ROW) {
        return 1;
    }
    return rc == SQLITE_DONE ? 0 : sql_err(s->db, rc, s->path, err, errlen);
}

int fw_store_has_patient(fw_store *s, const char *id, char *err, size_t errlen)
{
    if (!valid_id(id)) {
        return set_err(err, errlen, FW_STORE_EINVAL, "patient id: 1 to %d printable characters, no spaces",
                       FW_STORE_ID_MAX - 1);
    }
    return exists(s, "SELECT 1 FROM patients WHERE id = ?1", id, NULL, err, errlen);
}

static int insert_patient(fw_store *s, const char *id, const char *external_id, char *err,
                          size_t errlen)
{
    sqlite3_stmt *st = NULL;
    int rc = sqlite3_prepare_v2(s->db, "INSERT INTO patients (id, external_id) VALUES (?1, ?2)", -1,
                                &st, NULL);
    if (rc == SQLITE_OK) {
        sqlite3_bind_text(st, 1, id, -1, SQLITE_TRANSIENT);
        bind_text(st, 2, external_id);
        rc = sqlite3_step(st);
    }
    sqlite3_finalize(st);
    return rc == SQLITE_DONE ? 0 : sql_err(s->db, rc, s->path, err, errlen);
}

int fw_store_add_patient(fw_store *s, const char *id, const char *external_id, char *err,
                         size_t errlen)
{
    if (!valid_id(id)) {
        return set_err(err, errlen, FW_STORE_EINVAL, "patient id: 1 to %d printable characters, no spaces",
                       FW_STORE_ID_MAX - 1);
    }
    if (external_id != NULL && strlen(external_id) >= FW_STORE_TEXT_MAX) {
        return set_err(err, errlen, FW_STORE_EINVAL, "external id: longer than %d bytes",
                       FW_STORE_TEXT_MAX - 1);
    }
    int r = exec(s->db, "BEGIN IMMEDIATE", s->path, err, errlen);
    if (r != 0) {
        return r;
    }
    r = exists(s, "SELECT 1 FROM patients WHERE id = ?1", id, NULL, err, errlen);
    if (r == 1) {
        r = set_err(err, errlen, FW_STORE_EEXIST, "patient '%s' exists already", id);
    } else if (r == 0) {
        r = insert_patient(s, id, external_id, err, errlen);
    }
    if (r == 0) {
        r = exec(s->db, "COMMIT", s->path, err, errlen);
    }
    if (r != 0) {
        rollback(s->db);
    }
    return r;
}

/* ---- visits ------------------------------------------------------------------------------- */

static int check_visit(fw_store *s, const fw_visit *v, const fw_wound *w, char *err, size_t errlen)
{
    if (!valid_id(v->patient)) {
        return set_err(err, errlen, FW_STORE_EINVAL, "patient id: 1 to %d printable characters, no spaces",
                       FW_STORE_ID_MAX - 1);
    }
    if (!valid_id(v->wound)) {
        return set_err(err, errlen, FW_STORE_EINVAL, "wound id: 1 to %d printable characters, no spaces",
                       FW_STORE_ID_MAX - 1);
    }
    int64_t day;
    if (!valid_taken_at(v->taken_at, &day)) {
        return set_err(err, errlen, FW_STORE_EINVAL,
                       "visit date '%s': expected a real date YYYY-MM-DD (or YYYY-MM-DDTHH:MM:SSZ)",
                       v->taken_at);
    }
    time_t now = (time_t)s->now;
    struct tm lt;
    localtime_r(&now, &lt);
    int64_t today = days_from_civil(lt.tm_year + 1900, lt.tm_mon + 1, lt.tm_mday);
    if (day > today) {
        char t[11];
        fw_date_format(today, t);
        return set_err(err, errlen, FW_STORE_EINVAL, "visit date %.10s is in the future (today is %s)",
                       v->taken_at, t);
    }
    const double m[] = {v->area_mm2, v->volume_mm3, v->max_depth_mm, v->mean_depth_mm,
                        v->perimeter_mm, v->length_mm, v->width_mm};
    static const char *const names[] = {"area", "volume", "max depth", "mean depth",
                                        "perimeter", "length", "width"};
    for (int i = 0; i < 7; i++) {
        if (!isfinite(m[i]) || m[i] < 0) {
            return set_err(err, errlen, FW_STORE_EINVAL, "visit %s: %g is not a measurement",
                           names[i], m[i]);
        }
    }
    if (v->record_bytes > FW_STORE_RECORD_MAX) {
        return set_err(err, errlen, FW_STORE_EINVAL, "visit record: %zu bytes, over %d",
                       v->record_bytes, FW_STORE_RECORD_MAX);
    }
    if (w != NULL) {
        if (strcmp(w->patient, v->patient) != 0 || strcmp(w->wound, v->wound) != 0) {
            return set_err(err, errlen, FW_STORE_EINVAL, "the wound named is not the visit's");
        }
        if (fw_aetiology_name(w->aetiology) == NULL) {
            return set_err(err, errlen, FW_STORE_EINVAL, "wound aetiology: unknown (%d)", w->aetiology);
        }
        if (w->site_snomed[0] != '\0') {
            for (const char *p = w->site_snomed; *p; p++) {
                if (!isdigit((unsigned char)*p)) {
                    return set_err(err, errlen, FW_STORE_EINVAL,
                                   "site SNOMED CT code '%s': expected digits", w->site_snomed);
                }
            }
        }
    }
    return 0;
}

static int insert_wound(fw_store *s, const fw_wound *w, const char *first_seen, char *err,
                        size_t errlen)
{
    sqlite3_stmt *st = NULL;
    int rc = sqlite3_prepare_v2(s->db,
                                "INSERT INTO wounds (patient, id, site, site_snomed, aetiology, first_seen) "
                                "VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
                                -1, &st, NULL);
    if (rc == SQLITE_OK) {
        sqlite3_bind_text(st, 1, w->patient, -1, SQLITE_TRANSIENT);
        sqlite3_bind_text(st, 2, w->wound, -1, SQLITE_TRANSIENT);
        sqlite3_bind_text(st, 3, w->site, -1, SQLITE_TRANSIENT);
        bind_text(st, 4, w->site_snomed);
        sqlite3_bind_text(st, 5, fw_aetiology_name(w->aetiology), -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 6, first_seen, 10, SQLITE_TRANSIENT);
        rc = sqlite3_step(st);
    }
    sqlite3_finalize(st);
    return rc == SQLITE_DONE ? 0 : sql_err(s->db, rc, s->path, err, errlen);
}

static int insert_visit(fw_store *s, const fw_visit *v, int64_t *id, char *err, size_t errlen)
{
    sqlite3_stmt *st = NULL;
    int rc = sqlite3_prepare_v2(
        s->db,
        "INSERT INTO visits (patient, wound, taken_at, area_mm2, volume_mm3, max_depth_mm,"
        " mean_depth_mm, perimeter_mm, length_mm, width_mm, area_sd, volume_sd, max_depth_sd,"
        " perimeter_sd, length_sd, width_sd, margin_source, valid_fraction,"
        " valid_fraction_in_margin, warnings, record, capture_path, note, calibration_id,"
        " projected_area_mm2, bed_area_mm2, raised_volume_mm3, source)"
        " VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17,"
        " ?18, ?19, ?20, ?21, ?22, ?23, ?24, ?25, ?26, ?27, ?28)",
        -1, &st, NULL);
    if (rc == SQLITE_OK) {
        sqlite3_bind_text(st, 1, v->patient, -1, SQLITE_TRANSIENT);
        sqlite3_bind_text(st, 2, v->wound, -1, SQLITE_TRANSIENT);
        sqlite3_bind_text(st, 3, v->taken_at, -1, SQLITE_TRANSIENT);
        const double m[] = {v->area_mm2, v->volume_mm3, v->max_depth_mm, v->mean_depth_mm,
                            v->perimeter_mm, v->length_mm, v->width_mm, v->area_sd, v->volume_sd,
                            v->max_depth_sd, v->perimeter_sd, v->length_sd, v->width_sd};
        for (int i = 0; i < 13; i++) {
            bind_num(st, 4 + i, m[i]);
        }
        sqlite3_bind_text(st, 17, v->auto_margin ? "auto" : "outline", -1, SQLITE_STATIC);
        bind_num(st, 18, v->valid_fraction);
        bind_num(st, 19, v->valid_fraction_in_margin);
        sqlite3_bind_int(st, 20, v->nwarnings);
        if (v->record_bytes > 0) {
            sqlite3_bind_blob(st, 21, v->record, (int)v->record_bytes, SQLITE_TRANSIENT);
        } else {
            sqlite3_bind_null(st, 21);
        }
        bind_text(st, 22, v->capture_path);
        bind_text(st, 23, v->note);
        bind_text(st, 24, v->calibration_id);
        bind_num(st, 25, v->projected_area_mm2);
        bind_num(st, 26, v->bed_area_mm2);
        bind_num(st, 27, v->raised_volume_mm3);
        sqlite3_bind_text(st, 28, v->from_template ? "template" : "scan", -1, SQLITE_STATIC);
        rc = sqlite3_step(st);
    }
    sqlite3_finalize(st);
    if (rc != SQLITE_DONE) {
        return sql_err(s->db, rc, s->path, err, errlen);
    }
    *id = sqlite3_last_insert_rowid(s->db);
    return 0;
}

int fw_store_add_visit(fw_store *s, const fw_visit *v, const fw_wound *w, int64_t *id_out,
                       char *err, size_t errlen)
{
    int r = check_visit(s, v, w, err, errlen);
    if (r != 0) {
        return r;
    }
    r = exec(s->db, "BEGIN IMMEDIATE", s->path, err, errlen);
    if (r != 0) {
        return r;
    }
    int hp = exists(s, "SELECT 1 FROM patients WHERE id = ?1", v->patient, NULL, err, errlen);
    int hw = hp == 1 ? exists(s, "SELECT 1 FROM wounds WHERE patient = ?1 AND id = ?2", v->patient,
                              v->wound, err, errlen)
                     : hp;
    if (hp < 0) {
        r = hp;
    } else if (hw < 0) {
        r = hw;
    } else if (w == NULL && hp == 0) {
        r = set_err(err, errlen, FW_STORE_ENOENT, "unknown patient '%s'", v->patient);
    } else if (w == NULL && hw == 0) {
        r = set_err(err, errlen, FW_STORE_ENOENT, "patient '%s' has no wound '%s'", v->patient,
                    v->wound);
    }
    if (r == 0 && w != NULL && hp == 0) {
        r = insert_patient(s, v->patient, NULL, err, errlen);
    }
    if (r == 0 && w != NULL && hw == 0) {
        r = insert_wound(s, w, w->first_seen[0] ? w->first_seen : v->taken_at, err, errlen);
    } else if (r == 0 && w != NULL) {
        fw_wound old;
        r = fw_store_wound(s, v->patient, v->wound, &old, err, errlen);
        if (r == 0 && old.aetiology != w->aetiology) {
            r = set_err(err, errlen, FW_STORE_EEXIST,
                        "wound '%s' of patient '%s' is recorded as %s, not %s", v->wound, v->patient,
                        fw_aetiology_name(old.aetiology), fw_aetiology_name(w->aetiology));
        }
    }
    int64_t id = 0;
    if (r == 0) {
        r = insert_visit(s, v, &id, err, errlen);
    }
    if (r == 0 && hw == 1) {
        /* a visit older than the wound's first-seen date moves it back */
        sqlite3_stmt *st = NULL;
        int rc = sqlite3_prepare_v2(s->db,
                                    "UPDATE wounds SET first_seen = substr(?3, 1, 10) WHERE patient = ?1"
                                    " AND id = ?2 AND first_seen > substr(?3, 1, 10)",
                                    -1, &st, NULL);
        if (rc == SQLITE_OK) {
            sqlite3_bind_text(st, 1, v->patient, -1, SQLITE_TRANSIENT);
            sqlite3_bind_text(st, 2, v->wound, -1, SQLITE_TRANSIENT);
            sqlite3_bind_text(st, 3, v->taken_at, -1, SQLITE_TRANSIENT);
            rc = sqlite3_step(st);
        }
        sqlite3_finalize(st);
        if (rc != SQLITE_DONE) {
            r = sql_err(s->db, rc, s->path, err, errlen);
        }
    }
    if (r == 0) {
        int rc = sqlite3_exec(s->db, "COMMIT", NULL, NULL, NULL);
        if (rc != SQLITE_OK) {
            r = sql_err(s->db, rc, s->path, err, errlen);
        }
    }
    if (r != 0) {
        rollback(s->db);
        return r;
    }
    if (id_out != NULL) {
        *id_out = id;
    }
    return 0;
}

/* ---- reading -------------------------------------------------------------------------------- */

/* The first column of a wound's row that this store could not have written, or NULL. */
static const char *damaged_wound(sqlite3_stmt *st)
{
    int64_t day;
    const char *aet = col_text_ok(st, 4, 32, false) ? (const char *)sqlite3_column_text(st, 4) : NULL;
    const char *first = col_text_ok(st, 5, 11, false) ? (const char *)sqlite3_column_text(st, 5) : NULL;
    if (!col_text_ok(st, 2, FW_STORE_TEXT_MAX, false)) return "site";
    if (!col_text_ok(st, 3, FW_STORE_TEXT_MAX, true)) return "SNOMED CT code";
    if (fw_aetiology_parse(aet) < 0) return "aetiology";
    if (first == NULL || fw_date_parse(first, &day) != 0) return "first-seen date";
    return NULL;
}

/* Reads a wound's row (WOUND_COLS); FW_STORE_ECORRUPT when it is damaged. */
static int read_wound(fw_store *s, sqlite3_stmt *st, fw_wound *w, char *err, size_t errlen)
{
    const char *bad = damaged_wound(st);
    if (bad != NULL) {
        return set_err(err, errlen, FW_STORE_ECORRUPT,
                       "%s: a wound of patient '%.63s' is damaged (its %s is not one this store writes)",
                       s->path, (const char *)sqlite3_column_text(st, 0), bad);
    }
    memset(w, 0, sizeof *w);
    col_text(st, 0, w->patient, sizeof w->patient);
    col_text(st, 1, w->wound, sizeof w->wound);
    col_text(st, 2, w->site, sizeof w->site);
    col_text(st, 3, w->site_snomed, sizeof w->site_snomed);
    w->aetiology = fw_aetiology_parse((const char *)sqlite3_column_text(st, 4));
    col_text(st, 5, w->first_seen, sizeof w->first_seen);
    return 0;
}

#define WOUND_COLS "patient, id, site, site_snomed, aetiology, first_seen"

int fw_store_wound(fw_store *s, const char *patient, const char *wound, fw_wound *out, char *err,
                   size_t errlen)
{
    sqlite3_stmt *st = NULL;
    int rc = sqlite3_prepare_v2(s->db, "SELECT " WOUND_COLS " FROM wounds WHERE patient = ?1 AND id = ?2",
                                -1, &st, NULL);
    if (rc == SQLITE_OK) {
        sqlite3_bind_text(st, 1, patient, -1, SQLITE_TRANSIENT);
        sqlite3_bind_text(st, 2, wound, -1, SQLITE_TRANSIENT);
        rc = sqlite3_step(st);
    }
    int r = 0;
    if (rc == SQLITE_ROW) {
        r = read_wound(s, st, out, err, errlen);
    } else if (rc == SQLITE_DONE) {
        r = set_err(err, errlen, FW_STORE_ENOENT, "patient '%s' has no wound '%s'", patient, wound);
    } else {
        r = sql_err(s->db, rc, s->path, err, errlen);
    }
    sqlite3_finalize(st);
    return r;
}

/* Grows *list by one element of size sz; NULL when out of memory. */
static void *grow(void **list, int *cap, int n, size_t sz)
{
    if (n >= *cap) {
        int nc = *cap ? 2 * *cap : 16;
        void *p = realloc(*list, (size_t)nc * sz);
        if (p == NULL) {
            return NULL;
        }
        *list = p;
        *cap = nc;
    }
    return (char *)*list + (size_t)n * sz;
}

/* The end of a list query: the last step's rc or an earlier failure r; on failure the
 * list is freed and emptied. */
static int end_list(fw_store *s, sqlite3_stmt *st, int rc, int r, void **list, int *n, char *err,
                    size_t errlen)
{
    if (r == 0 && rc != SQLITE_DONE) {
        r = sql_err(s->db, rc, s->path, err, errlen);
    }
    sqlite3_finalize(st);
    if (r != 0) {
        free(*list);
        *list = NULL;
        *n = 0;
    }
    return r;
}

int fw_store_wounds(fw_store *s, const char *patient, fw_wound **list, int *n, char *err,
                    size_t errlen)
{
    *list = NULL;
    *n = 0;
    int r = fw_store_has_patient(s, patient, err, errlen);
    if (r == 0) {
        return set_err(err, errlen, FW_STORE_ENOENT, "unknown patient '%s'", patient);
    }
    if (r < 0) {
        return r;
    }
    sqlite3_stmt *st = NULL;
    int rc = sqlite3_prepare_v2(s->db, "SELECT " WOUND_COLS " FROM wounds WHERE patient = ?1 ORDER BY id",
                                -1, &st, NULL);
    if (rc != SQLITE_OK) {
        return sql_err(s->db, rc, s->path, err, errlen);
    }
    sqlite3_bind_text(st, 1, patient, -1, SQLITE_TRANSIENT);
    int cap = 0;
    r = 0;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        fw_wound *w = grow((void **)list, &cap, *n, sizeof **list);
        if (w == NULL) {
            r = set_err(err, errlen, FW_STORE_ENOMEM, "out of memory");
            break;
        }
        const char *bad = damaged_wound(st);
        if (bad != NULL) {
            const char *id = (const char *)sqlite3_column_text(st, 1);
            report_damaged(s, "%s: wound '%.63s' of patient '%.63s' cannot be read (its %s is not one this "
                           "store writes); it and its visits are skipped", s->path, id != NULL ? id : "?",
                           patient, bad);
            continue;
        }
        r = read_wound(s, st, w, err, errlen);
        if (r != 0) {
            break;
        }
        (*n)++;
    }
    return end_list(s, st, rc, r, (void **)list, n, err, errlen);
}

/* The first column of a visit's row (the SELECT of fw_store_visits) that this store could
 * not have written, or NULL. */
static const char *damaged_visit(sqlite3_stmt *st)
{
    static const char *const figures[] = {
        "area", "volume", "max depth", "mean depth", "perimeter", "length", "width",
        "area sd", "volume sd", "max depth sd", "perimeter sd", "length sd", "width sd"};
    int64_t day;
    if (!col_text_ok(st, 3, sizeof ((fw_visit *)0)->taken_at, false) ||
        !valid_taken_at((const char *)sqlite3_column_text(st, 3), &day)) {
        return "date";
    }
    for (int i = 0; i < 13; i++) {
        if (!col_figure_ok(st, 4 + i, i >= 7)) {
            return figures[i];
        }
    }
    const char *src = col_text_ok(st, 17, 8, false) ? (const char *)sqlite3_column_text(st, 17) : "";
    if (strcmp(src, "auto") != 0 && strcmp(src, "outline") != 0) return "margin source";
    if (!col_figure_ok(st, 18, true) || !col_figure_ok(st, 19, true)) return "valid fraction";
    if (sqlite3_column_type(st, 20) != SQLITE_INTEGER || sqlite3_column_int64(st, 20) < 0 ||
        sqlite3_column_int64(st, 20) > INT32_MAX) {
        return "warning count";
    }
    int rt = sqlite3_column_type(st, 21);
    if (rt != SQLITE_NULL && (rt != SQLITE_BLOB || sqlite3_column_bytes(st, 21) > FW_STORE_RECORD_MAX)) {
        return "record";
    }
    if (!col_text_ok(st, 22, FW_STORE_PATH_MAX, true)) return "capture path";
    if (!col_text_ok(st, 23, FW_STORE_NOTE_MAX, true)) return "note";
    if (!col_text_ok(st, 24, FW_STORE_TEXT_MAX, true)) return "calibration id";
    for (int i = 25; i < 28; i++) {
        if (!col_figure_ok(st, i, true)) return "projected, bed area or raised volume";
    }
    const char *kind = col_text_ok(st, 28, 16, false) ? (const char *)sqlite3_column_text(st, 28) : "";
    if (strcmp(kind, "scan") != 0 && strcmp(kind, "template") != 0) return "source";
    return NULL;
}

int fw_store_visits(fw_store *s, const char *patient, const char *wound, fw_visit **list, int *n,
                    char *err, size_t errlen)
{
    *list = NULL;
    *n = 0;
    sqlite3_stmt *st = NULL;
    int rc = sqlite3_prepare_v2(
        s->db,
        "SELECT id, patient, wound, taken_at, area_mm2, volume_mm3, max_depth_mm, mean_depth_mm,"
        " perimeter_mm, length_mm, width_mm, area_sd, volume_sd, max_depth_sd, perimeter_sd,"
        " length_sd, width_sd, margin_source, valid_fraction, valid_fraction_in_margin, warnings,"
        " record, capture_path, note, calibration_id, projected_area_mm2, bed_area_mm2,"
        " raised_volume_mm3, source FROM visits WHERE patient = ?1 AND wound = ?2"
        " ORDER BY taken_at, id",
        -1, &st, NULL);
    if (rc != SQLITE_OK) {
        return sql_err(s->db, rc, s->path, err, errlen);
    }
    sqlite3_bind_text(st, 1, patient, -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, 2, wound, -1, SQLITE_TRANSIENT);
    int cap = 0, r = 0;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        fw_visit *v = grow((void **)list, &cap, *n, sizeof **list);
        if (v == NULL) {
            r = set_err(err, errlen, FW_STORE_ENOMEM, "out of memory");
            break;
        }
        const char *bad = damaged_visit(st);
        if (bad != NULL) {
            report_damaged(s, "%s: visit %lld of patient '%.63s', wound '%.63s' cannot be read (its %s is "
                           "not one this store writes); it is skipped", s->path,
                           (long long)sqlite3_column_int64(st, 0), patient, wound, bad);
            continue;
        }
        memset(v, 0, sizeof *v);
        v->id = sqlite3_column_int64(st, 0);
        col_text(st, 1, v->patient, sizeof v->patient);
        col_text(st, 2, v->wound, sizeof v->wound);
        col_text(st, 3, v->taken_at, sizeof v->taken_at);
        double *m[] = {&v->area_mm2, &v->volume_mm3, &v->max_depth_mm, &v->mean_depth_mm,
                       &v->perimeter_mm, &v->length_mm, &v->width_mm, &v->area_sd, &v->volume_sd,
                       &v->max_depth_sd, &v->perimeter_sd, &v->length_sd, &v->width_sd};
        for (int i = 0; i < 13; i++) {
            *m[i] = col_num(st, 4 + i);
        }
        const char *src = (const char *)sqlite3_column_text(st, 17);
        v->auto_margin = src != NULL && strcmp(src, "auto") == 0;
        v->valid_fraction = col_num(st, 18);
        v->valid_fraction_in_margin = col_num(st, 19);
        v->nwarnings = sqlite3_column_int(st, 20);
        int nb = sqlite3_column_bytes(st, 21);
        const void *blob = sqlite3_column_blob(st, 21);
        if (blob != NULL && nb > 0 && nb <= FW_STORE_RECORD_MAX) {
            memcpy(v->record, blob, (size_t)nb);
            v->record_bytes = (size_t)nb;
        }
        col_text(st, 22, v->capture_path, sizeof v->capture_path);
        col_text(st, 23, v->note, sizeof v->note);
        col_text(st, 24, v->calibration_id, sizeof v->calibration_id);
        v->projected_area_mm2 = col_num(st, 25);
        v->bed_area_mm2 = col_num(st, 26);
        v->raised_volume_mm3 = col_num(st, 27);
        const char *kind = (const char *)sqlite3_column_text(st, 28);
        v->from_template = kind != NULL && strcmp(kind, "template") == 0;
        (*n)++;
    }
    return end_list(s, st, rc, r, (void **)list, n, err, errlen);
}
