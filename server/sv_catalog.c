/*
 * sv_catalog.c: the catalog of recordings, one row per recording in DATA_DIR/catalog.sqlite3,
 * and the only file that includes sqlite3.h. The server adds a row when a recording starts
 * (SV_REC_RUNNING, with its pid), rewrites it as the recording grows and when it closes;
 * crane-server --list-recordings reads the rows from another process and prints them with
 * sv_catalog_print().
 *
 * Two processes share the file, so it runs in WAL mode (a reader never blocks the writer
 * and sees the last committed state) with a busy timeout for the short moments SQLite
 * still locks (two writers, WAL recovery). The schema version lives in PRAGMA
 * user_version: 0 is a new file (the table is created), CATALOG_VERSION is ours, anything
 * newer was written by a newer server and is refused rather than guessed at.
 *
 * Every statement is a compile-time constant: values go in through bound parameters only.
 * The column list is one X-macro, so the CREATE TABLE, INSERT, UPDATE and SELECT agree on
 * names and order, and a column's index is the same in all of them.
 *
 * Schema versions: 1 had the recordings table alone; 2 adds each recording's score (its
 * assessment: score, passed, deductions) and the table of its deductions. A version 1 file
 * is migrated when it is opened (three ALTER TABLE ... ADD COLUMN and a CREATE TABLE in one
 * transaction): its rows stay, with no score (NULL, read as NaN) until a debrief fills it.
 */
#define _POSIX_C_SOURCE 200809L /* gmtime_r */

#include "server_local.h"

#include <sqlite3.h>

#include <errno.h>
#include <inttypes.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define CATALOG_VERSION 2
/* How long a statement waits for another connection's lock before it fails. It only ever
 * waits for another writer (WAL readers take no lock that blocks us), so it is short: it
 * runs on the server's loop thread. */
#define CATALOG_BUSY_MS 2000

/* Every column after id, in sv_rec_entry's order: name and declared type. duration_s may
 * be NULL because SQLite stores a bound NaN as NULL; it reads back as NaN. */
#define CATALOG_COLUMNS(X)                                                                         \
    X(parent_id, "INTEGER NOT NULL DEFAULT 0")                                                     \
    X(session_id, "INTEGER NOT NULL")                                                              \
    X(scenario, "TEXT NOT NULL")                                                                   \
    X(scenario_path, "TEXT NOT NULL")                                                              \
    X(file, "TEXT NOT NULL")                                                                       \
    X(start_unix_ms, "INTEGER NOT NULL")                                                           \
    X(end_unix_ms, "INTEGER NOT NULL")                                                             \
    X(duration_s, "REAL")                                                                          \
    X(seats, "TEXT NOT NULL")                                                                      \
    X(result, "INTEGER NOT NULL")                                                                  \
    X(collisions, "INTEGER NOT NULL")                                                              \
    X(lmi_warnings, "INTEGER NOT NULL")                                                            \
    X(lmi_cutouts, "INTEGER NOT NULL")                                                             \
    X(bytes, "INTEGER NOT NULL")                                                                   \
    X(pid, "INTEGER NOT NULL")                                                                     \
    X(score, "REAL")                                                                               \
    X(passed, "INTEGER NOT NULL DEFAULT 0")                                                        \
    X(deductions, "INTEGER NOT NULL DEFAULT 0")

/* COL_x is x's column in the SELECTs (id is 0) and its parameter in the INSERT and the
 * UPDATE (parameters count from 1); the UPDATE's WHERE id = ? is COL_COUNT. */
/* clang-format off */
enum {
    COL_id = 0,
#define CATALOG_ENUM(name, type) COL_##name,
    CATALOG_COLUMNS(CATALOG_ENUM)
#undef CATALOG_ENUM
    COL_COUNT
};

#define CATALOG_DECL(name, type) ", " #name " " type
#define CATALOG_NAME(name, type) ", " #name
#define CATALOG_PARAM(name, type) ", ?"
#define CATALOG_SET(name, type) ", " #name " = ?"

static const char SQL_CREATE[] =
    "CREATE TABLE IF NOT EXISTS recordings (id INTEGER PRIMARY KEY AUTOINCREMENT"
    CATALOG_COLUMNS(CATALOG_DECL) ")";
/* id NULL: AUTOINCREMENT picks the next id, never that of a deleted row. */
static const char SQL_INSERT[] =
    "INSERT INTO recordings (id" CATALOG_COLUMNS(CATALOG_NAME) ")"
    " VALUES (NULL" CATALOG_COLUMNS(CATALOG_PARAM) ")";
/* "SET id = id" only gives the list of assignments a head to hang ", x = ?" on. */
static const char SQL_UPDATE[] =
    "UPDATE recordings SET id = id" CATALOG_COLUMNS(CATALOG_SET) " WHERE id = ?";
static const char SQL_GET[] =
    "SELECT id" CATALOG_COLUMNS(CATALOG_NAME) " FROM recordings WHERE id = ?";
static const char SQL_LIST[] =
    "SELECT id" CATALOG_COLUMNS(CATALOG_NAME) " FROM recordings ORDER BY id";
/* Version 2's additions, which a version 1 file gets by migration. */
static const char SQL_MIGRATE_1_2[] =
    "ALTER TABLE recordings ADD COLUMN score REAL;"
    "ALTER TABLE recordings ADD COLUMN passed INTEGER NOT NULL DEFAULT 0;"
    "ALTER TABLE recordings ADD COLUMN deductions INTEGER NOT NULL DEFAULT 0";
static const char SQL_CREATE_DEDUCTIONS[] =
    "CREATE TABLE IF NOT EXISTS deductions (recording_id INTEGER NOT NULL, idx INTEGER NOT NULL,"
    " tick INTEGER NOT NULL, t REAL, kind TEXT NOT NULL, points REAL NOT NULL, text TEXT NOT NULL,"
    " PRIMARY KEY (recording_id, idx))";
static const char SQL_DEL_DEDUCTIONS[] = "DELETE FROM deductions WHERE recording_id = ?";
static const char SQL_ADD_DEDUCTION[] =
    "INSERT INTO deductions (recording_id, idx, tick, t, kind, points, text)"
    " VALUES (?, ?, ?, ?, ?, ?, ?)";
static const char SQL_GET_DEDUCTIONS[] =
    "SELECT tick, t, kind, points, text FROM deductions WHERE recording_id = ? ORDER BY idx";
/* clang-format on */

struct sv_catalog {
    sqlite3 *db;
    sqlite3_stmt *insert, *update, *get, *list;
    sqlite3_stmt *del_ded, *add_ded, *get_ded;
    char path[4096]; /* DATA_DIR/catalog.sqlite3, for messages */
};

/* A failure after open goes to stderr: the callers (a recording starting or closing) carry
 * on without the catalog, and the message is the only trace. */
static void catalog_report(const sv_catalog *c, const char *what)
{
    fprintf(stderr, "%s: %s: %s\n", c->path, what, sqlite3_errmsg(c->db));
}

/* Runs a constant statement that needs no parameters (pragmas, DDL, transactions). */
static int catalog_exec(sv_catalog *c, const char *sql, char *err, size_t errlen)
{
    if (sqlite3_exec(c->db, sql, NULL, NULL, NULL) == SQLITE_OK)
        return 0;
    snprintf(err, errlen, "%s: %s", c->path, sqlite3_errmsg(c->db));
    return SV_EIO;
}

/* Reads PRAGMA user_version. This is the first statement that reads the file, so a file
 * that is not a database fails here ("file is not a database"). */
static int catalog_version(sv_catalog *c, int *version, char *err, size_t errlen)
{
    sqlite3_stmt *st = NULL;
    int rc = sqlite3_prepare_v2(c->db, "PRAGMA user_version", -1, &st, NULL);
    if (rc == SQLITE_OK)
        rc = sqlite3_step(st);
    if (rc == SQLITE_ROW)
        *version = sqlite3_column_int(st, 0);
    else
        snprintf(err, errlen, "%s: %s", c->path, sqlite3_errmsg(c->db));
    sqlite3_finalize(st);
    return rc == SQLITE_ROW ? 0 : SV_EIO;
}

/* WAL is what lets --list-recordings read during a write. A file system without shared
 * memory keeps the old journal: the catalog still works, readers then wait on writers
 * (the busy timeout), so this is a warning and not a failure. */
static int catalog_wal(sv_catalog *c, char *err, size_t errlen)
{
    sqlite3_stmt *st = NULL;
    int rc = sqlite3_prepare_v2(c->db, "PRAGMA journal_mode = WAL", -1, &st, NULL);
    if (rc == SQLITE_OK)
        rc = sqlite3_step(st);
    if (rc != SQLITE_ROW) {
        snprintf(err, errlen, "%s: %s", c->path, sqlite3_errmsg(c->db));
        sqlite3_finalize(st);
        return SV_EIO;
    }
    const char *mode = (const char *)sqlite3_column_text(st, 0);
    if (!mode || strcmp(mode, "wal") != 0)
        fprintf(stderr, "%s: journal mode stays %s (no WAL here): readers wait for writers\n",
                c->path, mode ? mode : "unknown");
    sqlite3_finalize(st);
    return 0;
}

/* A new file gets the tables and the version, a version 1 file the columns and the table
 * of version 2, in one write transaction each. BEGIN IMMEDIATE takes the write lock first
 * and the version is read again under it, so two processes opening a new or an old catalog
 * at once create or migrate it once. */
static int catalog_setup(sv_catalog *c, char *err, size_t errlen)
{
    int version = 0;
    int rc = catalog_exec(c, "BEGIN IMMEDIATE", err, errlen);
    if (rc == 0)
        rc = catalog_version(c, &version, err, errlen);
    if (rc == 0 && (version == 0 || version == 1)) {
        rc = catalog_exec(c, version == 0 ? SQL_CREATE : SQL_MIGRATE_1_2, err, errlen);
        if (rc == 0)
            rc = catalog_exec(c, SQL_CREATE_DEDUCTIONS, err, errlen);
        /* PRAGMA takes no parameters; the version is a constant, not built at run time. */
        _Static_assert(CATALOG_VERSION == 2, "the PRAGMA below writes version 2");
        if (rc == 0)
            rc = catalog_exec(c, "PRAGMA user_version = 2", err, errlen);
    }
    if (rc == 0)
        return catalog_exec(c, "COMMIT", err, errlen);
    sqlite3_exec(c->db, "ROLLBACK", NULL, NULL, NULL);
    return rc;
}

static int catalog_prepare(sv_catalog *c, const char *sql, sqlite3_stmt **st, char *err,
                           size_t errlen)
{
    /* PERSISTENT: these live as long as the connection, which SQLite can allocate for. */
    if (sqlite3_prepare_v3(c->db, sql, -1, SQLITE_PREPARE_PERSISTENT, st, NULL) == SQLITE_OK)
        return 0;
    snprintf(err, errlen, "%s: %s", c->path, sqlite3_errmsg(c->db));
    return SV_EIO;
}

int sv_catalog_open(sv_catalog **out, const char *data_dir, char *err, size_t errlen)
{
    *out = NULL;
    if (!data_dir || !*data_dir) {
        snprintf(err, errlen, "catalog: no data directory given");
        return SV_EIO;
    }
    sv_catalog *c = calloc(1, sizeof *c);
    if (!c) {
        snprintf(err, errlen, "%s/%s: out of memory", data_dir, SV_CATALOG_FILE);
        return SV_EIO;
    }
    int len = snprintf(c->path, sizeof c->path, "%s/%s", data_dir, SV_CATALOG_FILE);
    if (len < 0 || (size_t)len >= sizeof c->path) {
        snprintf(err, errlen, "%s: path too long", data_dir);
        free(c);
        return SV_EIO;
    }
    /* NOMUTEX: one connection per sv_catalog, used from one thread (the header says so). */
    int rc = sqlite3_open_v2(
        c->path, &c->db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, NULL);
    if (rc != SQLITE_OK) {
        /* "unable to open database file" alone does not say why; the system's errno does. */
        int sys = c->db ? sqlite3_system_errno(c->db) : 0;
        if (sys)
            snprintf(err, errlen, "%s: %s (%s)", c->path,
                     c->db ? sqlite3_errmsg(c->db) : sqlite3_errstr(rc), strerror(sys));
        else
            snprintf(err, errlen, "%s: %s", c->path,
                     c->db ? sqlite3_errmsg(c->db) : sqlite3_errstr(rc));
        sv_catalog_close(c);
        return SV_EIO;
    }
    sqlite3_busy_timeout(c->db, CATALOG_BUSY_MS);

    int version = 0;
    rc = catalog_version(c, &version, err, errlen);
    if (rc == 0 && version > CATALOG_VERSION) {
        snprintf(err, errlen,
                 "%s: catalog schema version %d is newer than this server's %d (written by a "
                 "newer crane-server)",
                 c->path, version, CATALOG_VERSION);
        rc = SV_EIO;
    } else if (rc == 0 && version < 0) {
        snprintf(err, errlen, "%s: catalog schema version %d is not one of ours", c->path, version);
        rc = SV_EIO;
    }
    /* The journal mode only changes once the file is known to be ours. */
    if (rc == 0)
        rc = catalog_wal(c, err, errlen);
    /* Losing the last commits on a power cut is acceptable for a catalog (the recordings
     * themselves are on disk); an fsync per update on the loop thread is not. WAL keeps
     * the file consistent either way. */
    if (rc == 0)
        rc = catalog_exec(c, "PRAGMA synchronous = NORMAL", err, errlen);
    if (rc == 0 && version < CATALOG_VERSION)
        rc = catalog_setup(c, err, errlen);
    if (rc == 0)
        rc = catalog_prepare(c, SQL_INSERT, &c->insert, err, errlen);
    if (rc == 0)
        rc = catalog_prepare(c, SQL_UPDATE, &c->update, err, errlen);
    if (rc == 0)
        rc = catalog_prepare(c, SQL_GET, &c->get, err, errlen);
    if (rc == 0)
        rc = catalog_prepare(c, SQL_LIST, &c->list, err, errlen);
    if (rc == 0)
        rc = catalog_prepare(c, SQL_DEL_DEDUCTIONS, &c->del_ded, err, errlen);
    if (rc == 0)
        rc = catalog_prepare(c, SQL_ADD_DEDUCTION, &c->add_ded, err, errlen);
    if (rc == 0)
        rc = catalog_prepare(c, SQL_GET_DEDUCTIONS, &c->get_ded, err, errlen);
    if (rc != 0) {
        sv_catalog_close(c);
        return SV_EIO;
    }
    *out = c;
    return 0;
}

void sv_catalog_close(sv_catalog *c)
{
    if (!c)
        return;
    sqlite3_finalize(c->insert);
    sqlite3_finalize(c->update);
    sqlite3_finalize(c->get);
    sqlite3_finalize(c->list);
    sqlite3_finalize(c->del_ded);
    sqlite3_finalize(c->add_ded);
    sqlite3_finalize(c->get_ded);
    /* The last connection to close checkpoints the WAL into the file and removes it. */
    sqlite3_close(c->db);
    free(c);
}

/* Binds a fixed buffer without reading past it, even when the caller left it unterminated. */
static int bind_text(sqlite3_stmt *st, int col, const char *s, size_t cap)
{
    return sqlite3_bind_text(st, col, s, (int)strnlen(s, cap), SQLITE_TRANSIENT);
}

/* Binds parameters COL_parent_id..COL_pid from e. */
static int bind_entry(sqlite3_stmt *st, const sv_rec_entry *e)
{
    int rc = SQLITE_OK;
#define BIND(call)                                                                                 \
    if (rc == SQLITE_OK)                                                                           \
    rc = (call)
    BIND(sqlite3_bind_int64(st, COL_parent_id, e->parent_id));
    BIND(sqlite3_bind_int64(st, COL_session_id, (sqlite3_int64)e->session_id));
    BIND(bind_text(st, COL_scenario, e->scenario, sizeof e->scenario));
    BIND(bind_text(st, COL_scenario_path, e->scenario_path, sizeof e->scenario_path));
    BIND(bind_text(st, COL_file, e->file, sizeof e->file));
    BIND(sqlite3_bind_int64(st, COL_start_unix_ms, e->start_unix_ms));
    BIND(sqlite3_bind_int64(st, COL_end_unix_ms, e->end_unix_ms));
    BIND(sqlite3_bind_double(st, COL_duration_s, e->duration_s));
    BIND(bind_text(st, COL_seats, e->seats, sizeof e->seats));
    BIND(sqlite3_bind_int(st, COL_result, (int)e->result));
    BIND(sqlite3_bind_int(st, COL_collisions, e->collisions));
    BIND(sqlite3_bind_int(st, COL_lmi_warnings, e->lmi_warnings));
    BIND(sqlite3_bind_int(st, COL_lmi_cutouts, e->lmi_cutouts));
    BIND(sqlite3_bind_int64(st, COL_bytes, e->bytes));
    BIND(sqlite3_bind_int64(st, COL_pid, e->pid));
    BIND(sqlite3_bind_double(st, COL_score, e->score)); /* NaN binds as NULL */
    BIND(sqlite3_bind_int(st, COL_passed, e->passed));
    BIND(sqlite3_bind_int(st, COL_deductions, e->deductions));
#undef BIND
    return rc;
}

/* Copies a text column into a fixed buffer, truncated at a UTF-8 character boundary so a
 * cut name never ends in half a character. NULL (or an allocation failure) reads as "". */
static void column_text(sqlite3_stmt *st, int col, char *dst, size_t cap)
{
    const unsigned char *s = sqlite3_column_text(st, col);
    size_t n = s ? (size_t)sqlite3_column_bytes(st, col) : 0;
    if (n >= cap) {
        n = cap - 1;
        while (n > 0 && (s[n] & 0xC0) == 0x80)
            n--;
    }
    if (n)
        memcpy(dst, s, n);
    dst[n] = '\0';
}

/* An integer column clamped to int: the counters are ints in memory, 64-bit in the file. */
static int column_int(sqlite3_stmt *st, int col)
{
    sqlite3_int64 v = sqlite3_column_int64(st, col);
    return v > INT_MAX ? INT_MAX : v < INT_MIN ? INT_MIN : (int)v;
}

/* The current row of a SELECT (columns COL_id..COL_pid) into e. */
static void read_entry(sqlite3_stmt *st, sv_rec_entry *e)
{
    memset(e, 0, sizeof *e);
    e->id = sqlite3_column_int64(st, COL_id);
    e->parent_id = sqlite3_column_int64(st, COL_parent_id);
    e->session_id = (uint32_t)sqlite3_column_int64(st, COL_session_id);
    column_text(st, COL_scenario, e->scenario, sizeof e->scenario);
    column_text(st, COL_scenario_path, e->scenario_path, sizeof e->scenario_path);
    column_text(st, COL_file, e->file, sizeof e->file);
    e->start_unix_ms = sqlite3_column_int64(st, COL_start_unix_ms);
    e->end_unix_ms = sqlite3_column_int64(st, COL_end_unix_ms);
    e->duration_s = sqlite3_column_type(st, COL_duration_s) == SQLITE_NULL
                        ? NAN
                        : sqlite3_column_double(st, COL_duration_s);
    column_text(st, COL_seats, e->seats, sizeof e->seats);
    /* An unknown value (a newer server's result) is kept: sv_catalog_result_name() says
     * "unknown" for it. */
    e->result = (sv_rec_result)column_int(st, COL_result);
    e->collisions = column_int(st, COL_collisions);
    e->lmi_warnings = column_int(st, COL_lmi_warnings);
    e->lmi_cutouts = column_int(st, COL_lmi_cutouts);
    e->bytes = sqlite3_column_int64(st, COL_bytes);
    e->pid = sqlite3_column_int64(st, COL_pid);
    e->score = sqlite3_column_type(st, COL_score) == SQLITE_NULL
                   ? NAN
                   : sqlite3_column_double(st, COL_score);
    e->passed = column_int(st, COL_passed);
    e->deductions = column_int(st, COL_deductions);
}

/* Readies a cached statement for its next use and drops the copies of the bound text. */
static void catalog_done(sqlite3_stmt *st)
{
    sqlite3_reset(st);
    sqlite3_clear_bindings(st);
}

int sv_catalog_begin(sv_catalog *c, sv_rec_entry *e)
{
    if (!c || !e)
        return SV_EINVAL;
    int rc = bind_entry(c->insert, e);
    if (rc == SQLITE_OK)
        rc = sqlite3_step(c->insert);
    if (rc != SQLITE_DONE) {
        catalog_report(c, "adding a recording");
        catalog_done(c->insert);
        return SV_EIO;
    }
    e->id = sqlite3_last_insert_rowid(c->db);
    catalog_done(c->insert);
    return 0;
}

int sv_catalog_update(sv_catalog *c, const sv_rec_entry *e)
{
    if (!c || !e)
        return SV_EINVAL;
    if (e->id <= 0)
        return SV_EINVAL;
    int rc = bind_entry(c->update, e);
    if (rc == SQLITE_OK)
        rc = sqlite3_bind_int64(c->update, COL_COUNT, e->id);
    if (rc == SQLITE_OK)
        rc = sqlite3_step(c->update);
    if (rc != SQLITE_DONE) {
        catalog_report(c, "updating a recording");
        catalog_done(c->update);
        return SV_EIO;
    }
    /* SQLite counts every row the WHERE matched, changed values or not. */
    int found = sqlite3_changes(c->db) > 0;
    catalog_done(c->update);
    return found ? 0 : SV_EINVAL;
}

int sv_catalog_get(sv_catalog *c, int64_t id, sv_rec_entry *out)
{
    if (!c || !out)
        return SV_EINVAL;
    memset(out, 0, sizeof *out);
    if (id <= 0)
        return SV_EINVAL;
    int rc = sqlite3_bind_int64(c->get, 1, id);
    if (rc == SQLITE_OK)
        rc = sqlite3_step(c->get);
    int ret = 0;
    if (rc == SQLITE_ROW) {
        read_entry(c->get, out);
    } else if (rc == SQLITE_DONE) {
        ret = SV_EINVAL;
    } else {
        catalog_report(c, "reading a recording");
        ret = SV_EIO;
    }
    catalog_done(c->get);
    return ret;
}

/* Doubles the array *p of *cap elements of size `size` (16 at first). 0, or -1 with *p
 * unchanged when out of memory. */
static int grow(void **p, int *cap, size_t size)
{
    int ncap = *cap ? *cap * 2 : 16;
    void *grown = *cap > INT_MAX / 2 ? NULL : realloc(*p, (size_t)ncap * size);
    if (!grown)
        return -1;
    *p = grown;
    *cap = ncap;
    return 0;
}

int sv_catalog_list(sv_catalog *c, sv_rec_entry **out, int *n)
{
    if (!out || !n)
        return SV_EINVAL;
    *out = NULL;
    *n = 0;
    if (!c)
        return SV_EINVAL;
    sv_rec_entry *rows = NULL;
    int count = 0, cap = 0, rc;
    /* One statement, so one read transaction: the list is one consistent snapshot even
     * while a server writes. */
    while ((rc = sqlite3_step(c->list)) == SQLITE_ROW) {
        if (count == cap && grow((void **)&rows, &cap, sizeof *rows) != 0) {
            fprintf(stderr, "%s: listing recordings: out of memory at %d rows\n", c->path, count);
            free(rows);
            catalog_done(c->list);
            return SV_ENOMEM;
        }
        read_entry(c->list, &rows[count++]);
    }
    if (rc != SQLITE_DONE) {
        catalog_report(c, "listing recordings");
        free(rows);
        catalog_done(c->list);
        return SV_EIO;
    }
    catalog_done(c->list);
    *out = rows;
    *n = count;
    return 0;
}

int sv_catalog_set_deductions(sv_catalog *c, int64_t id, const sv_rec_deduction *d, int n)
{
    if (!c || id <= 0 || n < 0 || (n > 0 && !d))
        return SV_EINVAL;
    char err[4400];
    if (catalog_exec(c, "BEGIN IMMEDIATE", err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return SV_EIO;
    }
    int rc = sqlite3_bind_int64(c->del_ded, 1, id);
    if (rc == SQLITE_OK)
        rc = sqlite3_step(c->del_ded) == SQLITE_DONE ? SQLITE_OK : SQLITE_ERROR;
    catalog_done(c->del_ded);
    for (int i = 0; i < n && rc == SQLITE_OK; i++) {
        sqlite3_stmt *st = c->add_ded;
        rc = sqlite3_bind_int64(st, 1, id);
        if (rc == SQLITE_OK)
            rc = sqlite3_bind_int(st, 2, i);
        if (rc == SQLITE_OK)
            rc = sqlite3_bind_int64(st, 3, (sqlite3_int64)d[i].tick);
        if (rc == SQLITE_OK)
            rc = sqlite3_bind_double(st, 4, d[i].t);
        if (rc == SQLITE_OK)
            rc = bind_text(st, 5, d[i].kind, sizeof d[i].kind);
        if (rc == SQLITE_OK)
            rc = sqlite3_bind_double(st, 6, d[i].points);
        if (rc == SQLITE_OK)
            rc = bind_text(st, 7, d[i].text, sizeof d[i].text);
        if (rc == SQLITE_OK)
            rc = sqlite3_step(st) == SQLITE_DONE ? SQLITE_OK : SQLITE_ERROR;
        catalog_done(st);
    }
    if (rc != SQLITE_OK) {
        catalog_report(c, "storing deductions");
        sqlite3_exec(c->db, "ROLLBACK", NULL, NULL, NULL);
        return SV_EIO;
    }
    if (catalog_exec(c, "COMMIT", err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        sqlite3_exec(c->db, "ROLLBACK", NULL, NULL, NULL);
        return SV_EIO;
    }
    return 0;
}

int sv_catalog_deductions(sv_catalog *c, int64_t id, sv_rec_deduction **out, int *n)
{
    if (!out || !n)
        return SV_EINVAL;
    *out = NULL;
    *n = 0;
    if (!c)
        return SV_EINVAL;
    sv_rec_deduction *rows = NULL;
    int count = 0, cap = 0, rc = sqlite3_bind_int64(c->get_ded, 1, id);
    while (rc == SQLITE_OK || rc == SQLITE_ROW) {
        rc = sqlite3_step(c->get_ded);
        if (rc != SQLITE_ROW)
            break;
        if (count == cap && grow((void **)&rows, &cap, sizeof *rows) != 0) {
            free(rows);
            catalog_done(c->get_ded);
            return SV_ENOMEM;
        }
        sv_rec_deduction *d = &rows[count++];
        memset(d, 0, sizeof *d);
        d->tick = (uint64_t)sqlite3_column_int64(c->get_ded, 0);
        d->t = sqlite3_column_double(c->get_ded, 1);
        column_text(c->get_ded, 2, d->kind, sizeof d->kind);
        d->points = sqlite3_column_double(c->get_ded, 3);
        column_text(c->get_ded, 4, d->text, sizeof d->text);
    }
    if (rc != SQLITE_DONE) {
        catalog_report(c, "reading deductions");
        free(rows);
        catalog_done(c->get_ded);
        return SV_EIO;
    }
    catalog_done(c->get_ded);
    *out = rows;
    *n = count;
    return 0;
}

const char *sv_catalog_result_name(sv_rec_result r)
{
    switch (r) {
    case SV_REC_RUNNING:
        return "running";
    case SV_REC_COMPLETED:
        return "completed";
    case SV_REC_NOT_COMPLETED:
        return "not_completed";
    case SV_REC_INCOMPLETE:
        return "incomplete";
    }
    return "unknown";
}

/* ------------------------------------------------------------------------------------------
 * Printing. The table is for people (aligned columns, times in UTC, "-" for nothing); the
 * JSON is for programs and carries every field as stored.
 */

/* "2026-12-18 07:44:32" (UTC), or "-" when not set. */
static void format_start(char *buf, size_t cap, int64_t unix_ms)
{
    struct tm tm;
    /* Floor division, so a time before 1970 still lands on its own second. */
    int64_t s = unix_ms / 1000 - (unix_ms % 1000 < 0);
    time_t t = (time_t)s;
    if (unix_ms == 0 || (int64_t)t != s || !gmtime_r(&t, &tm) ||
        strftime(buf, cap, "%Y-%m-%d %H:%M:%S", &tm) == 0)
        snprintf(buf, cap, "-");
}

/* "mm:ss" under an hour, "h:mm:ss" from one, rounded to the second; "-" when unknown. */
static void format_duration(char *buf, size_t cap, double d)
{
    if (!(d >= 0 && d < 1e12)) { /* NaN fails both */
        snprintf(buf, cap, "-");
        return;
    }
    long long s = (long long)(d + 0.5);
    if (s < 3600)
        snprintf(buf, cap, "%02lld:%02lld", s / 60, s % 60);
    else
        snprintf(buf, cap, "%lld:%02lld:%02lld", s / 3600, s / 60 % 60, s % 60);
}

/* Columns of the table; numbers are right-aligned. */
enum {
    T_ID,
    T_PARENT,
    T_SESSION,
    T_SCENARIO,
    T_START,
    T_DURATION,
    T_RESULT,
    T_SCORE,
    T_COLLISIONS,
    T_WARNINGS,
    T_CUTOUTS,
    T_SEATS,
    T_FILE,
    T_COUNT
};

static const struct {
    const char *title;
    int right;
} table_cols[T_COUNT] = {
    {"id", 1},       {"parent", 1}, {"session", 1}, {"scenario", 0},   {"start (UTC)", 0},
    {"duration", 1}, {"result", 0}, {"score", 1},   {"collisions", 1}, {"warnings", 1},
    {"cutouts", 1},  {"seats", 0},  {"file", 0},
};

typedef struct {
    const char *cell[T_COUNT];
    char num[T_COUNT][32]; /* the cells that are formatted */
    char scenario[SIM_NAME_LEN], seats[512], file[512];
} table_row;

/* Copies a fixed buffer, so one left unterminated by its writer is cut at its size. */
static const char *table_text(char *dst, size_t dstcap, const char *src, size_t srccap)
{
    size_t n = strnlen(src, srccap < dstcap ? srccap : dstcap - 1);
    memcpy(dst, src, n);
    dst[n] = '\0';
    return n ? dst : "-";
}

static void table_fill(table_row *t, const sv_rec_entry *e)
{
    snprintf(t->num[T_ID], sizeof t->num[0], "%" PRId64, e->id);
    if (e->parent_id)
        snprintf(t->num[T_PARENT], sizeof t->num[0], "%" PRId64, e->parent_id);
    else
        snprintf(t->num[T_PARENT], sizeof t->num[0], "-");
    snprintf(t->num[T_SESSION], sizeof t->num[0], "%" PRIu32, e->session_id);
    format_start(t->num[T_START], sizeof t->num[0], e->start_unix_ms);
    format_duration(t->num[T_DURATION], sizeof t->num[0], e->duration_s);
    if (isfinite(e->score))
        snprintf(t->num[T_SCORE], sizeof t->num[0], "%.1f", e->score);
    else
        snprintf(t->num[T_SCORE], sizeof t->num[0], "-");
    snprintf(t->num[T_COLLISIONS], sizeof t->num[0], "%d", e->collisions);
    snprintf(t->num[T_WARNINGS], sizeof t->num[0], "%d", e->lmi_warnings);
    snprintf(t->num[T_CUTOUTS], sizeof t->num[0], "%d", e->lmi_cutouts);
    for (int i = 0; i < T_COUNT; i++)
        t->cell[i] = t->num[i];
    t->cell[T_SCENARIO] =
        table_text(t->scenario, sizeof t->scenario, e->scenario, sizeof e->scenario);
    t->cell[T_RESULT] = sv_catalog_result_name(e->result);
    t->cell[T_SEATS] = table_text(t->seats, sizeof t->seats, e->seats, sizeof e->seats);
    t->cell[T_FILE] = table_text(t->file, sizeof t->file, e->file, sizeof e->file);
}

/* Width on a terminal: characters, not bytes (a UTF-8 continuation byte adds nothing). */
static int text_width(const char *s)
{
    int w = 0;
    for (const unsigned char *p = (const unsigned char *)s; *p; p++)
        w += (*p & 0xC0) != 0x80;
    return w;
}

/* One cell padded to width. Control characters (a newline in a name) would break the
 * table's lines, so they print as '?'. */
static void table_cell(FILE *out, const char *s, int width, int right, int last)
{
    int pad = width - text_width(s);
    if (right)
        fprintf(out, "%*s", pad > 0 ? pad : 0, "");
    for (const unsigned char *p = (const unsigned char *)s; *p; p++)
        fputc(*p < 0x20 || *p == 0x7f ? '?' : *p, out);
    if (!right && !last)
        fprintf(out, "%*s", pad > 0 ? pad : 0, "");
}

static void print_table(FILE *out, const sv_rec_entry *rows, int n)
{
    int width[T_COUNT];
    for (int i = 0; i < T_COUNT; i++)
        width[i] = text_width(table_cols[i].title);
    table_row t;
    for (int r = 0; r < n; r++) {
        table_fill(&t, &rows[r]);
        for (int i = 0; i < T_COUNT; i++) {
            int w = text_width(t.cell[i]);
            if (w > width[i])
                width[i] = w;
        }
    }
    for (int i = 0; i < T_COUNT; i++) {
        if (i)
            fputs("  ", out);
        table_cell(out, table_cols[i].title, width[i], table_cols[i].right, i == T_COUNT - 1);
    }
    fputc('\n', out);
    if (n <= 0) {
        fputs("(no recordings)\n", out);
        return;
    }
    for (int r = 0; r < n; r++) {
        table_fill(&t, &rows[r]);
        for (int i = 0; i < T_COUNT; i++) {
            if (i)
                fputs("  ", out);
            table_cell(out, t.cell[i], width[i], table_cols[i].right, i == T_COUNT - 1);
        }
        fputc('\n', out);
    }
}

/* A JSON string of a fixed buffer. The largest field is 512 bytes and sim_json_string()
 * writes at most 6 bytes per input byte ("\u001f") plus the quotes. */
static void json_string(FILE *out, const char *key, const char *s, size_t cap)
{
    char text[512];
    char quoted[6 * sizeof text + 3];
    size_t n = strnlen(s, cap < sizeof text ? cap : sizeof text - 1);
    memcpy(text, s, n);
    text[n] = '\0';
    if (sim_json_string(quoted, sizeof quoted, text) < 0)
        snprintf(quoted, sizeof quoted, "null"); /* cannot happen with the sizes above */
    fprintf(out, "\"%s\": %s", key, quoted);
}

static void print_json(FILE *out, const sv_rec_entry *rows, int n)
{
    if (n <= 0) {
        fputs("[]\n", out);
        return;
    }
    fputs("[\n", out);
    for (int r = 0; r < n; r++) {
        const sv_rec_entry *e = &rows[r];
        char dur[64], score[64];
        if (sim_json_number(dur, sizeof dur, e->duration_s) < 0)
            snprintf(dur, sizeof dur, "null");
        if (sim_json_number(score, sizeof score, e->score) < 0)
            snprintf(score, sizeof score, "null");
        fprintf(out,
                "  {\"id\": %" PRId64 ", \"parent_id\": %" PRId64 ", \"session_id\": %" PRIu32 ", ",
                e->id, e->parent_id, e->session_id);
        json_string(out, "scenario", e->scenario, sizeof e->scenario);
        fputs(", ", out);
        json_string(out, "scenario_path", e->scenario_path, sizeof e->scenario_path);
        fputs(", ", out);
        json_string(out, "file", e->file, sizeof e->file);
        fprintf(out,
                ", \"start_unix_ms\": %" PRId64 ", \"end_unix_ms\": %" PRId64
                ", \"duration_s\": %s, ",
                e->start_unix_ms, e->end_unix_ms, dur);
        json_string(out, "seats", e->seats, sizeof e->seats);
        fprintf(out,
                ", \"result\": \"%s\", \"collisions\": %d, \"lmi_warnings\": %d, "
                "\"lmi_cutouts\": %d, \"bytes\": %" PRId64 ", \"pid\": %" PRId64
                ", \"score\": %s, \"passed\": %s, \"deductions\": %d}%s\n",
                sv_catalog_result_name(e->result), e->collisions, e->lmi_warnings, e->lmi_cutouts,
                e->bytes, e->pid, score, e->passed ? "true" : "false", e->deductions,
                r + 1 < n ? "," : "");
    }
    fputs("]\n", out);
}

void sv_catalog_print(FILE *out, const sv_rec_entry *rows, int n, int json)
{
    if (!rows)
        n = 0;
    if (json)
        print_json(out, rows, n);
    else
        print_table(out, rows, n);
}
