/*
 * test_catalog.c: the catalog of recordings (server/sv_catalog.c) on a real SQLite file in
 * a fresh temporary directory per test: rows round-trip every field, survive a reopen and
 * are seen by a second connection; missing rows, missing directories, foreign files and
 * newer schemas fail with their codes and messages; the table and the JSON print what a
 * person and a program need. The test sees SQLite only through the catalog's interface
 * (sv_catalog.c is the only file that includes sqlite3.h), so a newer schema is made by
 * patching the version field of the file's header.
 */
#define _POSIX_C_SOURCE 200809L /* mkdtemp, open_memstream */

#include "server_local.h"

#include <dirent.h>
#include <limits.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "../support/asserts.h"

/* cmocka 1.1.5 has no double assertion: this one prints both sides. */
#define assert_double_near(a, b, eps)                                                              \
    do {                                                                                           \
        double a_ = (a), b_ = (b);                                                                 \
        if (!(a_ - b_ <= (eps) && b_ - a_ <= (eps))) {                                             \
            print_error("%s = %.17g, %s = %.17g (tolerance %g)\n", #a, a_, #b, b_, (double)(eps)); \
            fail();                                                                                \
        }                                                                                          \
    } while (0)

typedef struct {
    char dir[64];
    char file[PATH_MAX];
} fixture;

static int fixture_setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    if (!f)
        return -1;
    snprintf(f->dir, sizeof f->dir, "/tmp/test_catalog.XXXXXX");
    if (!mkdtemp(f->dir)) {
        free(f);
        return -1;
    }
    snprintf(f->file, sizeof f->file, "%s/%s", f->dir, SV_CATALOG_FILE);
    *state = f;
    return 0;
}

/* Removes everything the test left in its directory (the file, its -wal and -shm). */
static int fixture_teardown(void **state)
{
    fixture *f = *state;
    DIR *d = opendir(f->dir);
    if (d) {
        struct dirent *de;
        while ((de = readdir(d)) != NULL) {
            if (strcmp(de->d_name, ".") == 0 || strcmp(de->d_name, "..") == 0)
                continue;
            char path[PATH_MAX];
            snprintf(path, sizeof path, "%s/%s", f->dir, de->d_name);
            unlink(path);
        }
        closedir(d);
    }
    int rc = rmdir(f->dir);
    free(f);
    return rc;
}

static sv_catalog *open_ok(const fixture *f)
{
    char err[512] = "";
    sv_catalog *c = NULL;
    int rc = sv_catalog_open(&c, f->dir, err, sizeof err);
    if (rc != 0)
        print_error("sv_catalog_open: %s\n", err);
    assert_int_equal(rc, 0);
    assert_non_null(c);
    return c;
}

/* Row i of the tests: every field distinct from the other rows' and from zero. */
static sv_rec_entry make_entry(int i)
{
    sv_rec_entry e;
    memset(&e, 0, sizeof e);
    e.parent_id = i > 1 ? i - 1 : 0;
    e.session_id = 4000000000u + (uint32_t)i; /* above INT32_MAX: the column is 64-bit */
    snprintf(e.scenario, sizeof e.scenario, "Tower lift %d", i);
    snprintf(e.scenario_path, sizeof e.scenario_path, "scenarios/s%d-tower-lift.json", i);
    snprintf(e.file, sizeof e.file, "/var/lib/crane/rec/%d.crec", i);
    e.start_unix_ms = 1797580672000LL + i * 1000; /* 2026-12-18 07:57:52 UTC + i s */
    e.end_unix_ms = 0;
    e.duration_s = 12.25 * i;
    snprintf(e.seats, sizeof e.seats, "operator C%d: Ann; signal: Bo, Cy", i);
    e.result = SV_REC_RUNNING;
    e.collisions = i;
    e.lmi_warnings = 10 * i;
    e.lmi_cutouts = 100 * i;
    e.bytes = 5000000000LL * i; /* above 4 GiB */
    e.pid = 40000 + i;
    e.score = i == 2 ? NAN : 100.0 - 7.5 * i; /* row 2 is not assessed */
    e.passed = i % 2;
    e.deductions = 3 * i;
    return e;
}

static void assert_entry_equal(const sv_rec_entry *a, const sv_rec_entry *b)
{
    assert_int_equal(a->id, b->id);
    assert_int_equal(a->parent_id, b->parent_id);
    assert_int_equal(a->session_id, b->session_id);
    assert_string_equal(a->scenario, b->scenario);
    assert_string_equal(a->scenario_path, b->scenario_path);
    assert_string_equal(a->file, b->file);
    assert_int_equal(a->start_unix_ms, b->start_unix_ms);
    assert_int_equal(a->end_unix_ms, b->end_unix_ms);
    assert_double_near(a->duration_s, b->duration_s, 1e-9);
    assert_string_equal(a->seats, b->seats);
    assert_int_equal(a->result, b->result);
    assert_int_equal(a->collisions, b->collisions);
    assert_int_equal(a->lmi_warnings, b->lmi_warnings);
    assert_int_equal(a->lmi_cutouts, b->lmi_cutouts);
    assert_int_equal(a->bytes, b->bytes);
    assert_int_equal(a->pid, b->pid);
    if (isnan(b->score))
        assert_nan(a->score);
    else
        assert_double_near(a->score, b->score, 1e-9);
    assert_int_equal(a->passed, b->passed);
    assert_int_equal(a->deductions, b->deductions);
}

/* Adds rows 1..3 and closes row 2 (completed, with an end time and new counts). */
static void add_three(sv_catalog *c, sv_rec_entry rows[3])
{
    for (int i = 0; i < 3; i++) {
        rows[i] = make_entry(i + 1);
        rows[i].id = 99; /* ignored */
        assert_int_equal(sv_catalog_begin(c, &rows[i]), 0);
        assert_int_equal(rows[i].id, i + 1);
    }
    rows[1].result = SV_REC_COMPLETED;
    rows[1].end_unix_ms = rows[1].start_unix_ms + 3661000;
    rows[1].duration_s = 3661.5;
    rows[1].collisions = 7;
    rows[1].lmi_cutouts = 0;
    rows[1].bytes = 123;
    snprintf(rows[1].file, sizeof rows[1].file, "/var/lib/crane/rec/2-closed.crec");
    assert_int_equal(sv_catalog_update(c, &rows[1]), 0);
}

static void assert_lists(sv_catalog *c, const sv_rec_entry *want, int n_want)
{
    sv_rec_entry *rows = NULL;
    int n = -1;
    assert_int_equal(sv_catalog_list(c, &rows, &n), 0);
    assert_int_equal(n, n_want);
    for (int i = 0; i < n; i++)
        assert_entry_equal(&rows[i], &want[i]);
    free(rows);
}

static void rows_round_trip_every_field_in_id_order(void **state)
{
    fixture *f = *state;
    sv_catalog *c = open_ok(f);
    sv_rec_entry want[3];
    add_three(c, want);

    sv_rec_entry got;
    assert_int_equal(sv_catalog_get(c, 2, &got), 0);
    assert_entry_equal(&got, &want[1]);
    assert_int_equal(got.result, SV_REC_COMPLETED);
    assert_lists(c, want, 3);
    sv_catalog_close(c);
}

static void a_reopened_catalog_keeps_its_rows_and_ids(void **state)
{
    fixture *f = *state;
    sv_catalog *c = open_ok(f);
    sv_rec_entry want[4];
    add_three(c, want);
    sv_catalog_close(c);
    assert_int_equal(access(f->file, F_OK), 0);

    c = open_ok(f);
    assert_lists(c, want, 3);
    /* Ids go on from the last one. */
    want[3] = make_entry(4);
    assert_int_equal(sv_catalog_begin(c, &want[3]), 0);
    assert_int_equal(want[3].id, 4);
    assert_lists(c, want, 4);
    sv_catalog_close(c);
}

static void a_second_connection_reads_what_the_first_writes(void **state)
{
    fixture *f = *state;
    sv_catalog *writer = open_ok(f);
    sv_rec_entry want[4];
    add_three(writer, want);

    /* The writer stays open (as a running server does) while another reader comes. */
    sv_catalog *reader = open_ok(f);
    assert_lists(reader, want, 3);
    want[3] = make_entry(4);
    assert_int_equal(sv_catalog_begin(writer, &want[3]), 0);
    assert_lists(reader, want, 4);
    want[3].result = SV_REC_NOT_COMPLETED;
    assert_int_equal(sv_catalog_update(writer, &want[3]), 0);
    sv_rec_entry got;
    assert_int_equal(sv_catalog_get(reader, 4, &got), 0);
    assert_entry_equal(&got, &want[3]);
    /* And the other way round: either may write. */
    sv_rec_entry more = make_entry(5);
    assert_int_equal(sv_catalog_begin(reader, &more), 0);
    assert_int_equal(more.id, 5);
    assert_int_equal(sv_catalog_get(writer, 5, &got), 0);
    assert_entry_equal(&got, &more);
    sv_catalog_close(reader);
    sv_catalog_close(writer);
}

static void get_and_update_of_a_missing_id_are_einval(void **state)
{
    fixture *f = *state;
    sv_catalog *c = open_ok(f);
    sv_rec_entry e = make_entry(1), got;
    assert_int_equal(sv_catalog_get(c, 1, &got), SV_EINVAL);
    e.id = 1;
    assert_int_equal(sv_catalog_update(c, &e), SV_EINVAL);
    assert_int_equal(sv_catalog_begin(c, &e), 0);
    assert_int_equal(sv_catalog_get(c, 2, &got), SV_EINVAL);
    assert_int_equal(sv_catalog_get(c, 0, &got), SV_EINVAL);
    assert_int_equal(sv_catalog_get(c, -1, &got), SV_EINVAL);
    e.id = 2;
    assert_int_equal(sv_catalog_update(c, &e), SV_EINVAL);
    e.id = 0;
    assert_int_equal(sv_catalog_update(c, &e), SV_EINVAL);
    /* The existing row is untouched by the failed calls. */
    e.id = 1;
    assert_int_equal(sv_catalog_get(c, 1, &got), 0);
    assert_entry_equal(&got, &e);
    sv_catalog_close(c);
}

static void an_empty_catalog_lists_nothing(void **state)
{
    fixture *f = *state;
    sv_catalog *c = open_ok(f);
    sv_rec_entry *rows = (sv_rec_entry *)&rows;
    int n = -1;
    assert_int_equal(sv_catalog_list(c, &rows, &n), 0);
    assert_int_equal(n, 0);
    free(rows);
    sv_catalog_close(c);
}

static void opening_in_a_missing_directory_is_eio_naming_the_path(void **state)
{
    fixture *f = *state;
    char dir[128], err[512] = "";
    snprintf(dir, sizeof dir, "%s/no-such-dir", f->dir);
    sv_catalog *c = (sv_catalog *)&c;
    assert_int_equal(sv_catalog_open(&c, dir, err, sizeof err), SV_EIO);
    assert_null(c);
    char path[256];
    snprintf(path, sizeof path, "%s/%s: ", dir, SV_CATALOG_FILE);
    if (strncmp(err, path, strlen(path)) != 0)
        print_error("err = \"%s\"\n", err);
    assert_prefix(err, path);
    assert_contains(err, "No such file or directory");
    assert_int_equal(access(dir, F_OK), -1); /* nothing created */
}

static void write_file(const char *path, const char *text)
{
    FILE *fp = fopen(path, "wb");
    assert_non_null(fp);
    assert_int_equal(fputs(text, fp) >= 0, 1);
    assert_int_equal(fclose(fp), 0);
}

static void a_file_that_is_not_a_database_is_eio_and_left_alone(void **state)
{
    fixture *f = *state;
    static const char text[] = "rows: 1, 2, 3\nthis is a text file, not a catalog\n";
    write_file(f->file, text);
    char err[512] = "";
    sv_catalog *c = NULL;
    assert_int_equal(sv_catalog_open(&c, f->dir, err, sizeof err), SV_EIO);
    assert_null(c);
    if (!strstr(err, "not a database"))
        print_error("err = \"%s\"\n", err);
    assert_prefix(err, f->file);
    assert_contains(err, "not a database");

    char back[sizeof text + 16] = "";
    FILE *fp = fopen(f->file, "rb");
    assert_non_null(fp);
    size_t n = fread(back, 1, sizeof back - 1, fp);
    fclose(fp);
    assert_int_equal(n, strlen(text));
    assert_string_equal(back, text);
}

/* A newer server's catalog: PRAGMA user_version is the big-endian 32-bit field at offset
 * 60 of the file's header. */
static void a_catalog_from_a_newer_server_is_refused(void **state)
{
    fixture *f = *state;
    sv_catalog *c = open_ok(f);
    sv_rec_entry e = make_entry(1);
    assert_int_equal(sv_catalog_begin(c, &e), 0);
    sv_catalog_close(c); /* the last close folds the WAL into the file */

    FILE *fp = fopen(f->file, "r+b");
    assert_non_null(fp);
    unsigned char v[4];
    assert_int_equal(fseek(fp, 60, SEEK_SET), 0);
    assert_int_equal(fread(v, 1, 4, fp), 4);
    assert_int_equal(v[0] << 24 | v[1] << 16 | v[2] << 8 | v[3], 2);
    static const unsigned char three[4] = {0, 0, 0, 3};
    assert_int_equal(fseek(fp, 60, SEEK_SET), 0);
    assert_int_equal(fwrite(three, 1, 4, fp), 4);
    assert_int_equal(fclose(fp), 0);

    char err[512] = "";
    assert_int_equal(sv_catalog_open(&c, f->dir, err, sizeof err), SV_EIO);
    assert_null(c);
    if (!strstr(err, "version 3"))
        print_error("err = \"%s\"\n", err);
    assert_prefix(err, f->file);
    assert_contains(err, "version 3");
    assert_contains(err, "newer");
}

/* A name that fills its buffer without a terminator is stored whole (up to the buffer's
 * size) and read back cut at a character boundary, never in half a UTF-8 character. */
static void an_unterminated_name_is_read_back_cut_at_a_character(void **state)
{
    fixture *f = *state;
    sv_catalog *c = open_ok(f);
    sv_rec_entry e = make_entry(1), got;
    for (size_t i = 0; i + 1 < sizeof e.scenario; i += 2)
        memcpy(&e.scenario[i], "\xc3\xa4", 2); /* "ä" */
    assert_int_equal(sizeof e.scenario % 2, 0);
    assert_int_equal(sv_catalog_begin(c, &e), 0);
    assert_int_equal(sv_catalog_get(c, e.id, &got), 0);
    assert_int_equal(strlen(got.scenario), sizeof e.scenario - 2);
    assert_memory_equal(got.scenario, e.scenario, sizeof e.scenario - 2);
    sv_catalog_close(c);
}

static void result_names_are_the_json_words(void **state)
{
    (void)state;
    assert_string_equal(sv_catalog_result_name(SV_REC_RUNNING), "running");
    assert_string_equal(sv_catalog_result_name(SV_REC_COMPLETED), "completed");
    assert_string_equal(sv_catalog_result_name(SV_REC_NOT_COMPLETED), "not_completed");
    assert_string_equal(sv_catalog_result_name(SV_REC_INCOMPLETE), "incomplete");
    assert_string_equal(sv_catalog_result_name((sv_rec_result)9), "unknown");
}

/* What sv_catalog_print writes, as a malloc'd string. */
static char *print_to_string(const sv_rec_entry *rows, int n, int json)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *fp = open_memstream(&buf, &len);
    assert_non_null(fp);
    sv_catalog_print(fp, rows, n, json);
    assert_int_equal(fclose(fp), 0);
    /* A copy: GCC 12's Release build takes buf, whose address open_memstream kept, for a
     * pointer that may point at buf itself (-Wdangling-pointer) once it is compared. */
    char *text = strdup(buf);
    assert_non_null(text);
    free(buf);
    return text;
}

/* Characters (not bytes) from s to p: where a column starts on a terminal. */
static int column_of(const char *s, const char *p)
{
    int w = 0;
    for (; s < p; s++)
        w += ((unsigned char)*s & 0xC0) != 0x80;
    return w;
}

static void the_table_has_one_header_line_and_aligned_columns(void **state)
{
    fixture *f = *state;
    sv_catalog *c = open_ok(f);
    sv_rec_entry want[3];
    add_three(c, want);
    snprintf(want[2].scenario, sizeof want[2].scenario, "Hub über Dach");
    want[2].parent_id = 2;
    want[2].duration_s = 65.4;
    want[2].result = SV_REC_INCOMPLETE;
    assert_int_equal(sv_catalog_update(c, &want[2]), 0);
    sv_rec_entry *rows = NULL;
    int n = 0;
    assert_int_equal(sv_catalog_list(c, &rows, &n), 0);
    assert_int_equal(n, 3);
    char *text = print_to_string(rows, n, 0);
    free(rows);
    sv_catalog_close(c);

    char *lines[8] = {0};
    int n_lines = 0;
    for (char *save = NULL, *l = strtok_r(text, "\n", &save); l && n_lines < 8;
         l = strtok_r(NULL, "\n", &save))
        lines[n_lines++] = l;
    assert_int_equal(n_lines, 4);

    /* The header names every column, in order. */
    static const char *titles[] = {"id",       "parent",   "session", "scenario",
                                   "start",    "duration", "result",  "collisions",
                                   "warnings", "cutouts",  "seats",   "file"};
    const char *p = lines[0];
    for (size_t i = 0; i < sizeof titles / sizeof titles[0]; i++) {
        const char *q = strstr(p, titles[i]);
        if (!q)
            print_error("header \"%s\" lacks \"%s\" after column %d\n", lines[0], titles[i],
                        column_of(lines[0], p));
        assert_non_null(q);
        p = q + strlen(titles[i]);
    }

    /* Row 1: running, no parent. Row 2: h:mm:ss. Row 3: mm:ss, a parent, UTF-8. */
    assert_contains(lines[1], "2026-12-18 07:57:53");
    assert_contains(lines[1], "running");
    assert_contains(lines[1], "00:12");
    assert_contains(lines[1], "Tower lift 1");
    assert_contains(lines[1], "operator C1: Ann; signal: Bo, Cy");
    assert_contains(lines[1], "/var/lib/crane/rec/1.crec");
    assert_contains(lines[1], "4000000001");
    assert_contains(lines[2], "1:01:02");
    assert_contains(lines[2], "completed");
    assert_contains(lines[2], "2-closed.crec");
    assert_contains(lines[3], "01:05");
    assert_contains(lines[3], "incomplete");
    assert_contains(lines[3], "Hub über Dach");

    /* Left-aligned columns start where their title does, counted in characters. */
    int col_start = column_of(lines[0], strstr(lines[0], "start"));
    int col_result = column_of(lines[0], strstr(lines[0], "result"));
    int col_file = column_of(lines[0], strstr(lines[0], "file"));
    for (int r = 1; r <= 3; r++) {
        char date[32];
        snprintf(date, sizeof date, "2026-12-18 07:57:5%d", 2 + r);
        assert_int_equal(column_of(lines[r], strstr(lines[r], date)), col_start);
        assert_int_equal(column_of(lines[r], strstr(lines[r], "/var/lib")), col_file);
    }
    assert_int_equal(column_of(lines[1], strstr(lines[1], "running")), col_result);
    assert_int_equal(column_of(lines[3], strstr(lines[3], "incomplete")), col_result);
    /* Right-aligned numbers end where their title does: the parent of row 3. */
    const char *parent = strstr(lines[0], "parent");
    int parent_end = column_of(lines[0], parent) + (int)strlen("parent");
    assert_int_equal(lines[3][parent_end - 1], '2');
    assert_int_equal(lines[1][parent_end - 1], '-');
    free(text);
}

static void an_empty_table_prints_its_header_and_no_recordings(void **state)
{
    (void)state;
    char *text = print_to_string(NULL, 0, 0);
    const char *nl = strchr(text, '\n');
    assert_non_null(nl);
    assert_prefix(text, "id");
    assert_contains(text, "file");
    assert_int_lt(strstr(text, "file") - text, nl - text); /* on the header line */
    assert_string_equal(nl + 1, "(no recordings)\n");
    free(text);

    text = print_to_string(NULL, 0, 1);
    assert_string_equal(text, "[]\n");
    free(text);
}

static void json_carries_every_field_with_strings_escaped(void **state)
{
    fixture *f = *state;
    sv_catalog *c = open_ok(f);
    sv_rec_entry want[3];
    add_three(c, want);
    snprintf(want[0].scenario, sizeof want[0].scenario, "Lift \"A\" \\ B");
    snprintf(want[0].seats, sizeof want[0].seats, "operator C1: Ann\tBo\nCy\x01");
    want[0].result = SV_REC_NOT_COMPLETED;
    assert_int_equal(sv_catalog_update(c, &want[0]), 0);
    sv_rec_entry *rows = NULL;
    int n = 0;
    assert_int_equal(sv_catalog_list(c, &rows, &n), 0);
    assert_int_equal(n, 3);
    char *text = print_to_string(rows, n, 1);
    free(rows);
    sv_catalog_close(c);

    /* One array, one object per row, separated by commas. */
    assert_int_equal(text[0], '[');
    assert_int_ge(strlen(text), 3);
    assert_string_equal(text + strlen(text) - 2, "]\n");
    int objects = 0;
    for (const char *p = text; (p = strstr(p, "{\"id\": ")) != NULL; p++)
        objects++;
    assert_int_equal(objects, 3);
    assert_contains(text, "},\n");
    /* No raw control characters inside the strings: only the newlines between rows. */
    int newlines = 0;
    for (const char *p = text; *p; p++) {
        if ((unsigned char)*p < 0x20 && *p != '\n')
            fail_msg("control byte 0x%02x at offset %td of the listing", (unsigned char)*p,
                     p - text);
        newlines += *p == '\n';
    }
    assert_int_equal(newlines, 5);

    static const char *want_text[] = {
        "{\"id\": 1, \"parent_id\": 0, \"session_id\": 4000000001, ",
        "\"scenario\": \"Lift \\\"A\\\" \\\\ B\"",
        "\"scenario_path\": \"scenarios/s1-tower-lift.json\"",
        "\"file\": \"/var/lib/crane/rec/1.crec\"",
        "\"start_unix_ms\": 1797580673000",
        "\"end_unix_ms\": 0",
        "\"duration_s\": 12.25",
        "\"seats\": \"operator C1: Ann\\tBo\\nCy\\u0001\"",
        "\"result\": \"not_completed\"",
        "\"collisions\": 1",
        "\"lmi_warnings\": 10",
        "\"lmi_cutouts\": 100",
        "\"bytes\": 5000000000",
        "\"pid\": 40001, \"score\": 92.5, \"passed\": true, \"deductions\": 3}",
        "\"score\": null, \"passed\": false, \"deductions\": 6}",
        "{\"id\": 2, \"parent_id\": 1, \"session_id\": 4000000002, ",
        "\"end_unix_ms\": 1797584335000",
        "\"duration_s\": 3661.5",
        "\"result\": \"completed\"",
        "\"bytes\": 123",
        "\"result\": \"running\"",
        "\"pid\": 40003, \"score\": 77.5, \"passed\": true, \"deductions\": 9}\n]",
    };
    for (size_t i = 0; i < sizeof want_text / sizeof want_text[0]; i++) {
        if (!strstr(text, want_text[i]))
            print_error("JSON lacks %s:\n%s", want_text[i], text);
        assert_contains(text, want_text[i]);
    }
    free(text);
}

/* Copies the file at src to dst; 0 or -1. */
static int copy_file(const char *src, const char *dst)
{
    FILE *in = fopen(src, "rb"), *out = fopen(dst, "wb");
    char buf[4096];
    size_t n;
    int rc = in && out ? 0 : -1;
    while (rc == 0 && (n = fread(buf, 1, sizeof buf, in)) > 0)
        rc = fwrite(buf, 1, n, out) == n ? 0 : -1;
    if (in)
        fclose(in);
    if (out && fclose(out) != 0)
        rc = -1;
    return rc;
}

/* tests/data/catalog/catalog-v1.sqlite3 is a version 1 catalog (the schema of commit e71005e,
 * made with Python's sqlite3 and the CREATE TABLE of that sv_catalog.c) with two rows. It is
 * migrated on open: both rows keep every field, have no score, and take scores and
 * deductions from then on; the file says version 2 afterwards. */
static void a_version_1_catalog_is_migrated_without_losing_its_rows(void **state)
{
    fixture *f = *state;
    assert_int_equal(copy_file(CRANE_SOURCE_DIR "/tests/data/catalog/catalog-v1.sqlite3", f->file),
                     0);
    sv_catalog *c = open_ok(f);
    sv_rec_entry *rows = NULL;
    int n = 0;
    assert_int_equal(sv_catalog_list(c, &rows, &n), 0);
    assert_int_equal(n, 2);
    assert_int_equal(rows[0].id, 1);
    assert_string_equal(rows[0].scenario, "Quick lift (v1)");
    assert_string_equal(rows[0].file, "/data/recordings/a.crec");
    assert_int_equal(rows[0].start_unix_ms, 1797580672000LL);
    assert_double_near(rows[0].duration_s, 28.5, 0);
    assert_string_equal(rows[0].seats, "operator/TC1: op");
    assert_int_equal(rows[0].result, SV_REC_COMPLETED);
    assert_int_equal(rows[0].collisions, 2);
    assert_int_equal(rows[0].lmi_warnings, 3);
    assert_int_equal(rows[0].bytes, 12345);
    assert_int_equal(rows[1].parent_id, 1);
    assert_int_equal(rows[1].lmi_cutouts, 1);
    assert_string_equal(rows[1].seats, "operator/TC1: op; signal: sg");
    for (int i = 0; i < n; i++) {
        assert_nan(rows[i].score);
        assert_int_equal(rows[i].deductions, 0);
    }
    rows[1].score = 64;
    rows[1].deductions = 1;
    assert_int_equal(sv_catalog_update(c, &rows[1]), 0);
    sv_rec_deduction d = {.tick = 1234, .t = 1234 / 120.0, .kind = "collision", .points = 10};
    snprintf(d.text, sizeof d.text, "truck_cab/bundle 0.42 m/s");
    assert_int_equal(sv_catalog_set_deductions(c, rows[1].id, &d, 1), 0);
    sv_rec_entry got;
    assert_int_equal(sv_catalog_get(c, 2, &got), 0);
    assert_entry_equal(&got, &rows[1]);
    free(rows);
    sv_catalog_close(c);

    FILE *fp = fopen(f->file, "rb");
    assert_non_null(fp);
    unsigned char v[4];
    assert_int_equal(fseek(fp, 60, SEEK_SET), 0);
    assert_int_equal(fread(v, 1, 4, fp), 4);
    fclose(fp);
    assert_int_equal(v[0] << 24 | v[1] << 16 | v[2] << 8 | v[3], 2);
    /* and once migrated it opens as version 2 with the deduction kept */
    c = open_ok(f);
    sv_rec_deduction *back = NULL;
    assert_int_equal(sv_catalog_deductions(c, 2, &back, &n), 0);
    assert_int_equal(n, 1);
    assert_string_equal(back[0].text, "truck_cab/bundle 0.42 m/s");
    free(back);
    sv_catalog_close(c);
}

/* A recording's deductions round-trip in order, are replaced as a whole, and belong to
 * their recording only. */
static void deductions_are_kept_per_recording_in_order(void **state)
{
    fixture *f = *state;
    sv_catalog *c = open_ok(f);
    sv_rec_entry e1 = make_entry(1), e2 = make_entry(2);
    assert_int_equal(sv_catalog_begin(c, &e1), 0);
    assert_int_equal(sv_catalog_begin(c, &e2), 0);
    sv_rec_deduction d[3];
    memset(d, 0, sizeof d);
    for (int i = 0; i < 3; i++) {
        d[i].tick = 100u * (unsigned)(3 - i);
        d[i].t = d[i].tick / 120.0;
        snprintf(d[i].kind, sizeof d[i].kind, "kind%d", i);
        d[i].points = 1.5 * (i + 1);
        snprintf(d[i].text, sizeof d[i].text, "what <%d> & \"why\"", i);
    }
    assert_int_equal(sv_catalog_set_deductions(c, e1.id, d, 3), 0);
    assert_int_equal(sv_catalog_set_deductions(c, e2.id, d + 2, 1), 0);
    sv_rec_deduction *back = NULL;
    int n = 0;
    assert_int_equal(sv_catalog_deductions(c, e1.id, &back, &n), 0);
    assert_int_equal(n, 3);
    for (int i = 0; i < 3; i++) {
        assert_int_equal(back[i].tick, d[i].tick);
        assert_double_near(back[i].t, d[i].t, 0);
        assert_string_equal(back[i].kind, d[i].kind);
        assert_double_near(back[i].points, d[i].points, 0);
        assert_string_equal(back[i].text, d[i].text);
    }
    free(back);
    assert_int_equal(sv_catalog_set_deductions(c, e1.id, d + 1, 1), 0);
    assert_int_equal(sv_catalog_deductions(c, e1.id, &back, &n), 0);
    assert_int_equal(n, 1);
    assert_string_equal(back[0].kind, "kind1");
    free(back);
    assert_int_equal(sv_catalog_deductions(c, e2.id, &back, &n), 0);
    assert_int_equal(n, 1);
    assert_string_equal(back[0].kind, "kind2");
    free(back);
    assert_int_equal(sv_catalog_deductions(c, 99, &back, &n), 0);
    assert_int_equal(n, 0);
    assert_null(back);
    sv_catalog_close(c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
#define T(name) cmocka_unit_test_setup_teardown(name, fixture_setup, fixture_teardown)
        T(a_version_1_catalog_is_migrated_without_losing_its_rows),
        T(deductions_are_kept_per_recording_in_order),
        T(rows_round_trip_every_field_in_id_order),
        T(a_reopened_catalog_keeps_its_rows_and_ids),
        T(a_second_connection_reads_what_the_first_writes),
        T(get_and_update_of_a_missing_id_are_einval),
        T(an_empty_catalog_lists_nothing),
        T(opening_in_a_missing_directory_is_eio_naming_the_path),
        T(a_file_that_is_not_a_database_is_eio_and_left_alone),
        T(a_catalog_from_a_newer_server_is_refused),
        T(an_unterminated_name_is_read_back_cut_at_a_character),
        cmocka_unit_test(result_names_are_the_json_words),
        T(the_table_has_one_header_line_and_aligned_columns),
        cmocka_unit_test(an_empty_table_prints_its_header_and_no_recordings),
        T(json_carries_every_field_with_strings_escaped),
#undef T
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
