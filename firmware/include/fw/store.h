/*
 * The device's record store: patients, their wounds and every visit's measurement, in
 * one SQLite database file (docs/records.md).
 *
 *   patients  a pseudonymous device-local id (what captures, logs, reports and exports
 *             carry) and an optional external identifier (a hospital number) that only
 *             the store holds;
 *   wounds    per patient: a device-local id, the body site as text with an optional
 *             SNOMED CT code, the aetiology and the first-seen date;
 *   visits    per wound: date and time, every metric with its sd, margin source,
 *             quality, the compact pde_record blob, the capture's path when kept, a
 *             free-text note, the calibration's id and the source (a scan, or a
 *             template from manual measurements: schema 2).
 *
 * Schemas: 1 the first; 2 adds visits.source ('scan' | 'template', default 'scan'),
 * so a store of schema 1 migrates on open with every visit a scan and nothing else
 * changed.
 *
 * Safety: the schema carries a version (PRAGMA user_version) and is migrated from every
 * earlier version on open, in one transaction; a file written by a newer WoundScan, a
 * SQLite file that is not a WoundScan store and a damaged file (its pages, cells or
 * indexes: PRAGMA integrity_check) are refused. A row that this store could not have
 * written (a value that breaks the schema's CHECK or NOT NULL constraints or is of
 * another type, a record that is not a blob or is too long: another program's, a damaged
 * disk's) does not refuse the store: the readers skip that row and report it, and the
 * rest reads as stored; nothing is deleted or rewritten. Foreign keys are on, the
 * journal is WAL with synchronous=FULL (a visit that fw_store_add_visit reported
 * committed survives a crash or a power cut), a new file is created with mode 0600. A
 * visit is one transaction: it creates the patient and the wound when asked to, and
 * either all of it is stored or nothing.
 *
 * Errors: every function returns 0, or a negative FW_STORE_E* code with a one-line
 * reason in err (no newline). A refused call changes nothing in the store.
 *
 * A store handle serves one thread at a time; several processes may open one file
 * (a writer waits up to busy_timeout_ms for another's transaction, then refuses).
 */
#ifndef WOUNDSCAN_FW_STORE_H
#define WOUNDSCAN_FW_STORE_H

#include <stdbool.h>
#include <stddef.h>

#include "fw/status.h"
#include <stdint.h>

#define FW_STORE_SCHEMA_VERSION 2
#define FW_STORE_APPLICATION_ID 0x57534e44 /* "WSND" in the SQLite header */

#define FW_STORE_ID_MAX 64        /* patient and wound ids: 1..63 bytes */
#define FW_STORE_TEXT_MAX 256     /* site, SNOMED code, external id, calibration id */
#define FW_STORE_NOTE_MAX 1024
#define FW_STORE_PATH_MAX 1024
#define FW_STORE_RECORD_MAX 1024  /* the pde_record blob */

/* The store's codes are the firmware's (fw/status.h), so fw_status_message words them */
enum fw_store_error {
    FW_STORE_EINVAL = FW_EINVAL,     /* bad argument: an id, a date, a metric */
    FW_STORE_ENOENT = FW_ENOENT,     /* unknown patient or wound */
    FW_STORE_EBUSY = FW_EBUSY,       /* locked by another program */
    FW_STORE_EFULL = FW_EFULL,       /* the disk is full */
    FW_STORE_ECORRUPT = FW_ECORRUPT, /* not a WoundScan store, or damaged */
    FW_STORE_EVERSION = FW_EVERSION, /* written by a newer WoundScan */
    FW_STORE_EIO = FW_EIO,           /* any other SQLite or file error */
    FW_STORE_ENOMEM = FW_ENOMEM,
    FW_STORE_EEXIST = FW_EEXIST      /* the wound exists with another aetiology/patient */
};

typedef enum fw_aetiology {
    FW_AET_VENOUS = 0,
    FW_AET_DIABETIC_FOOT = 1,
    FW_AET_PRESSURE = 2,
    FW_AET_ARTERIAL = 3,
    FW_AET_SURGICAL = 4,
    FW_AET_OTHER = 5
} fw_aetiology;
#define FW_AET_COUNT 6

/* "venous", "diabetic-foot", "pressure", "arterial", "surgical", "other"; NULL when out
 * of range. fw_aetiology_parse returns the value or -1. */
const char *fw_aetiology_name(int a);
int fw_aetiology_parse(const char *s);

typedef struct fw_store fw_store;

typedef struct fw_store_opts {
    const char *vfs;           /* a registered SQLite VFS by name; NULL: the default */
    int busy_timeout_ms;       /* wait for another writer; 0: 250, < 0: do not wait */
    int64_t now;               /* the time a "future" date is judged against, Unix
                                  seconds; 0: the clock */
    /* A row the readers skip (see fw_store_visits) is reported here, one line (no
     * newline) naming the store, the patient, the wound or visit and what is wrong;
     * NULL: not reported (fw_store_damaged_rows still counts it). */
    void (*damaged)(void *ctx, const char *line);
    void *damaged_ctx;
} fw_store_opts;

typedef struct fw_wound {
    char patient[FW_STORE_ID_MAX];
    char wound[FW_STORE_ID_MAX];
    char site[FW_STORE_TEXT_MAX];       /* "left lateral malleolus"; may be empty */
    char site_snomed[FW_STORE_TEXT_MAX];/* a SNOMED CT code, or empty */
    int aetiology;                      /* fw_aetiology */
    char first_seen[11];                /* YYYY-MM-DD */
} fw_wound;

/* One visit's measurement. Lengths in mm, areas mm², volumes mm³; an sd < 0 or NaN is
 * stored as unknown (NULL) and read back as NaN. */
typedef struct fw_visit {
    int64_t id;                         /* set by the store */
    char patient[FW_STORE_ID_MAX];
    char wound[FW_STORE_ID_MAX];
    char taken_at[32];                  /* YYYY-MM-DDTHH:MM:SSZ (or just YYYY-MM-DD) */
    double area_mm2, volume_mm3, max_depth_mm, mean_depth_mm, perimeter_mm, length_mm,
        width_mm;
    double area_sd, volume_sd, max_depth_sd, perimeter_sd, length_sd, width_sd;
    double projected_area_mm2, bed_area_mm2, raised_volume_mm3; /* NaN: not measured */
    bool auto_margin;                   /* margin proposed automatically, else outlined */
    double valid_fraction, valid_fraction_in_margin;
    int nwarnings;                      /* quality warnings when measured */
    uint8_t record[FW_STORE_RECORD_MAX];
    size_t record_bytes;
    char capture_path[FW_STORE_PATH_MAX]; /* empty: not kept */
    char note[FW_STORE_NOTE_MAX];
    char calibration_id[FW_STORE_TEXT_MAX];
    bool from_template;                 /* a PDE template from manual measurements
                                         * (visit --manual), not a scan (schema 2) */
} fw_visit;

/* Opens (creating it, mode 0600, when missing) and migrates the store at path. opts may
 * be NULL. *out is the handle (fw_store_close). */
int fw_store_open(const char *path, const fw_store_opts *opts, fw_store **out, char *err,
                  size_t errlen);
/* Closes the handle (NULL: nothing). */
void fw_store_close(fw_store *s);

/* The schema version of the open file (FW_STORE_SCHEMA_VERSION after a migration). */
int fw_store_schema_version(fw_store *s);

/* Adds a patient: id is the device-local pseudonym (1..63 printable bytes, no
 * spaces), external_id may be NULL. An existing id: FW_STORE_EEXIST. */
int fw_store_add_patient(fw_store *s, const char *id, const char *external_id, char *err,
                         size_t errlen);
/* 1 when the patient exists, 0 when not, or a negative code. */
int fw_store_has_patient(fw_store *s, const char *id, char *err, size_t errlen);

/* Stores one visit, in one transaction. When wound is not NULL, the patient and the
 * wound are created when they do not exist (wound->patient/wound must equal the
 * visit's; an existing wound's aetiology must match: FW_STORE_EEXIST). When wound is
 * NULL, an unknown patient or wound is refused (FW_STORE_ENOENT). Refused too: a bad
 * id, a taken_at that is not a real date or lies after today (opts.now), a negative or
 * non-finite metric, a record over FW_STORE_RECORD_MAX. On success the new visit's id
 * is written to *id_out (id_out may be NULL); v is not changed. */
int fw_store_add_visit(fw_store *s, const fw_visit *v, const fw_wound *wound, int64_t *id_out,
                       char *err, size_t errlen);

/* The wounds of a patient (ordered by id), malloc'ed into *list (free()); *n its length.
 * An unknown patient: FW_STORE_ENOENT. A damaged wound row (below) is skipped and
 * reported (opts.damaged), and so, through it, are its visits. */
int fw_store_wounds(fw_store *s, const char *patient, fw_wound **list, int *n, char *err,
                    size_t errlen);
/* One wound: FW_STORE_ENOENT when unknown, FW_STORE_ECORRUPT (naming the column) when
 * its row is damaged. */
int fw_store_wound(fw_store *s, const char *patient, const char *wound, fw_wound *out, char *err,
                   size_t errlen);

/* The visits of a wound, sorted by taken_at (then by id), malloc'ed into *list (free());
 * *n its length (0 allowed).
 * Reading back (here, fw_store_wound and fw_store_wounds): a row this store could not
 * have written, left by another program or a damaged disk (a date that is not a real
 * date, a measurement that is not a finite number >= 0, a negative sd, an unknown margin
 * source, visit source or aetiology, a warning count that is not a count, text too long
 * for its field or holding a NUL, a value of another type, a record that is not a blob
 * or is over FW_STORE_RECORD_MAX) is skipped: it is left out of the list, counted
 * (fw_store_damaged_rows) and reported to opts.damaged in one line naming the patient,
 * the wound, the visit and the column. Nothing is changed; the other visits and wounds
 * read as stored (so `woundscan history` and `export` show every readable visit and
 * warn of the rest). The record blob's bytes are the caller's to check
 * (pde_record_decode refuses a damaged one). */
int fw_store_visits(fw_store *s, const char *patient, const char *wound, fw_visit **list, int *n,
                    char *err, size_t errlen);

/* Checks the file's structure (PRAGMA integrity_check, with CHECK constraints left to
 * the readers, and a NOT NULL failure too): 0 when sound, FW_STORE_ECORRUPT with the
 * first line of damage. fw_store_open runs it. */
int fw_store_check(fw_store *s, char *err, size_t errlen);

/* The rows the readers skipped as damaged since the store was opened. */
int fw_store_damaged_rows(const fw_store *s);

/* Calendar dates as days since 1970-01-01 (proleptic Gregorian). fw_date_parse reads
 * "YYYY-MM-DD" (anything after the 10th byte is ignored when it starts with 'T' or ' ')
 * and returns 0, or FW_EINVAL when it is not a real date; fw_date_format writes "YYYY-MM-DD"
 * into buf (>= 11 bytes). */
int fw_date_parse(const char *s, int64_t *days);
void fw_date_format(int64_t days, char *buf);

#endif
