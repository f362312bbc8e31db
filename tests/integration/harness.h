/*
 * harness.h: what the integration tests share: starting the real crane-server and
 * crane-client binaries as child processes (bounded in time, killed on failure, and killed
 * with the test process if it dies), reading the server's seat lines, and reading back the
 * clients' JSON-lines events and CSV files.
 *
 * Children are tracked in a caller-owned it_procs (no globals); it_procs_kill_all() in a
 * test's teardown leaves nothing running whatever failed.
 */
#ifndef CRANE_IT_HARNESS_H
#define CRANE_IT_HARNESS_H

#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

#define IT_MAX_PROCS 32
#define IT_MAX_SEATS 16

typedef struct {
    pid_t pid[IT_MAX_PROCS];
    int n;
} it_procs;

typedef struct {
    uint32_t session;
    char role[16];
    char crane[32];
    char code[32];
} it_seat;

typedef struct {
    pid_t pid;
    int out_fd; /* the server's stdout, kept open so it never gets SIGPIPE */
    uint16_t port;
    it_seat seats[IT_MAX_SEATS];
    int n_seats;
    char err_path[512];
} it_server;

/* Seconds on CLOCK_MONOTONIC, the clock of the clients' mono_s CSV column. */
double it_now(void);
void it_sleep(double s);

/* Path of a binary in the build's bin folder (CRANE_BIN_DIR), in a static-free buffer. */
void it_bin(char *out, size_t n, const char *name);
/* Creates a fresh folder /tmp/crane-it-NAME-XXXXXX for a test's files; 0 or -1. */
int it_tmpdir(char *out, size_t n, const char *name);

/* Starts argv (argv[0] a path, NULL-terminated) with stdout and stderr to files (NULL:
 * /dev/null) and registers it. The child dies with the test (PR_SET_PDEATHSIG). Returns the
 * pid, or -1. */
pid_t it_spawn(it_procs *ps, const char *const *argv, const char *out_path, const char *err_path);
/* Waits up to timeout_s for pid to exit; returns its exit status (128 + signal when killed
 * by one), or -1 after killing it on the timeout. Unregisters it. */
int it_wait(it_procs *ps, pid_t pid, double timeout_s);
/* 1 while pid runs. */
int it_alive(pid_t pid);
/* it_alive(), and when pid does not run, how it ended ("exited with status 2", "killed by
 * signal 9 (Killed)") in why. The ended child is reaped: it_wait() cannot tell it again. */
int it_alive_why(pid_t pid, char *why, size_t n);
/* it_alive() as an assert (include <cmocka.h> first): fails naming what (a process's role
 * in the test), its pid and how it ended, after printing the end of its stderr file
 * err_path (NULL: none). */
#define it_assert_alive(pid, what, err_path)                                                       \
    do {                                                                                           \
        pid_t pid_ = (pid);                                                                        \
        const char *err_ = (err_path);                                                             \
        char why_[96];                                                                             \
        if (!it_alive_why(pid_, why_, sizeof why_)) {                                              \
            if (err_)                                                                              \
                it_file_print_tail(err_, 2000);                                                    \
            fail_msg("%s (pid %d) is not running: %s", (what), (int)pid_, why_);                   \
        }                                                                                          \
    } while (0)
/* Sends SIGTERM (a clean stop request) / SIGKILL (an abrupt end) to pid. */
void it_term(pid_t pid);
void it_kill(pid_t pid);
/* SIGKILLs and reaps every registered child. */
void it_procs_kill_all(it_procs *ps);

/* Starts crane-server --bind 127.0.0.1 --port 0 plus extra (NULL-terminated, may be NULL),
 * stderr to err_path, and reads its stdout up to "ready" (at most timeout_s). 0 or -1. */
int it_server_start(it_procs *ps, it_server *s, const char *const *extra, const char *err_path,
                    double timeout_s);
/* The code of the first seat with this role (and crane, when not NULL), or NULL. */
const char *it_server_code(const it_server *s, const char *role, const char *crane);
/* SIGTERM, then waits; returns the exit status (or -1 after a SIGKILL on the timeout). */
int it_server_stop(it_procs *ps, it_server *s, double timeout_s);

/* What most tests set up around each case: a fresh folder for its files and a crane-server
 * (its stderr in DIR/server.err). Embed it in a test's own fixture struct. */
typedef struct {
    it_procs ps;
    it_server srv;
    char dir[256];
} it_fixture;

/* Zeroes f, creates /tmp/crane-it-NAME-XXXXXX and starts crane-server with server_args as
 * it_server_start() does (15 s to get ready). 0; or -1 after a message on stderr saying
 * where to look, with nothing left running. */
int it_fixture_start(it_fixture *f, const char *name, const char *const *server_args);
/* SIGKILLs and reaps every child and closes the server's pipe; the folder stays, with the
 * files a failure is read from. f may be NULL. */
void it_fixture_stop(it_fixture *f);
/* The set-up most tests share: allocates size bytes (zeroed) for a test's fixture whose
 * first member is an it_fixture (or that is one) and starts that with "--scenario
 * SCENARIO_PATH" as it_fixture_start() does. Returns it, or NULL after a message on stderr,
 * with nothing left running. */
void *it_fixture_create(size_t size, const char *name, const char *scenario_path);
/* The set-up of a test that writes files or starts its servers itself: allocates size
 * bytes (zeroed) for a fixture whose first member is an it_fixture (or that is one) and
 * makes its folder /tmp/crane-it-NAME-XXXXXX; starts nothing. Returns it, or NULL after a
 * message on stderr. */
void *it_fixture_open(size_t size, const char *name);
/* Starts f's crane-server with server_args as it_server_start() does (stderr in
 * DIR/server.err), with timeout_s to get ready. 0, or -1 after a message on stderr saying
 * where to look. */
int it_fixture_serve(it_fixture *f, const char *const *server_args, double timeout_s);
/* Stops the it_fixture at the start of f and frees f; f may be NULL. A failed set-up calls
 * it itself: cmocka runs no teardown after one. */
void it_fixture_destroy(void *f);
/* The cmocka teardown of a fixture from it_fixture_create() or it_fixture_open():
 * it_fixture_destroy(*state). Returns 0. */
int it_fixture_teardown(void **state);

/* Starts crane-client --headless --connect 127.0.0.1:port --code code --name name with
 * --events DIR/NAME.jsonl, --csv DIR/NAME.csv and stderr to DIR/NAME.err, plus extra
 * arguments (NULL-terminated, may be NULL). Returns the pid, or -1. */
pid_t it_client_start(it_procs *ps, uint16_t port, const char *code, const char *name,
                      const char *dir, const char *const *extra);
/* it_client_start(), then waits at most timeout_s for "joined session" in DIR/NAME.err.
 * Returns the pid once joined; -1 when it did not start or join, after printing the end of
 * its stderr and what it waited for. */
pid_t it_client_join(it_procs *ps, uint16_t port, const char *code, const char *name,
                     const char *dir, const char *const *extra, double timeout_s);
/* DIR/NAME.EXT into out. */
void it_client_file(char *out, size_t n, const char *dir, const char *name, const char *ext);
/* it_wait() for the client NAME that it_client_start() started in dir; when its status is
 * not 0, prints it with its stderr (DIR/NAME.err). Returns the status. */
int it_client_wait(it_procs *ps, pid_t pid, const char *dir, const char *name, double timeout_s);

/* Runs argv (argv[0] a path, NULL-terminated) to completion, at most timeout_s, with stdout
 * to out_path (NULL: /dev/null) and stderr to err_path; returns its exit status, after
 * printing its stderr when that is not 0 (-1 after killing it on the timeout). */
int it_run(it_procs *ps, const char *const *argv, const char *out_path, const char *err_path,
           double timeout_s);

/* Joins the server on 127.0.0.1:port with a code through the client core (cl_client of
 * client.h) within timeout_s. Returns the joined client (cl_client_destroy() it), or NULL. */
struct cl_client *it_join(uint16_t port, const char *code, const char *name, double timeout_s);

/* Waits until the file contains needle (at most timeout_s). 1 found, 0 not. */
int it_file_wait_for(const char *path, const char *needle, double timeout_s);
/* Prints the file's last max_bytes on stderr, for a failure message. */
void it_file_print_tail(const char *path, size_t max_bytes);
/* it_file_wait_for() as an assert (include <cmocka.h> first): when the text does not come,
 * the test fails naming the file and the text, after printing the end of the file. */
#define it_assert_file_wait_for(path, needle, timeout_s)                                           \
    do {                                                                                           \
        const char *path_ = (path), *needle_ = (needle);                                           \
        double timeout_ = (timeout_s);                                                             \
        if (!it_file_wait_for(path_, needle_, timeout_)) {                                         \
            it_file_print_tail(path_, 2000);                                                       \
            fail_msg("%s: no \"%s\" within %g s", path_, needle_, timeout_);                       \
        }                                                                                          \
    } while (0)
/* Writes text into the file at path (created or emptied). 0, or -1 after a message on
 * stderr naming the file. */
int it_write_file(const char *path, const char *text);
/* The whole file, malloc'd and NUL-terminated, or NULL. */
char *it_read_file(const char *path, size_t *len);
/* The value of "key=NUMBER" in a file (e.g. the client's stats line), or NaN. */
double it_file_stat(const char *path, const char *key);

/* A client's events file, parsed. */
typedef struct {
    uint32_t seq, tick;
    char type[32];
    char a[80], b[80];
    int has_point;
    double point[3];
} it_event;

/* Reads up to max events from a JSON-lines file; returns how many, or -1 (bad line). */
int it_read_events(const char *path, it_event *out, int max);
/* Whether n clients saw the same events: from the first seq that every list has, up to
 * index end[i] of list i, the lists must hold the same events (seq, tick, type, a, b) in
 * the same order. Fills start[i] (the index in list i of that first seq) and returns the
 * common length, or -1 with the first difference in why. */
int it_events_agree(const it_event *const *ev, const int *end, int n, int *start, char *why,
                    size_t whylen);
/* Events of the type in ev[0..n). */
int it_count_events(const it_event *ev, int n, const char *type);
/* When ev[0..n) has `deadman` events (the server released an operator's levers: its
 * station sent nothing for longer than its lead plus the 250 ms grace, at 1x a bot the
 * machine did not run for about 0.45 s), a sentence saying how many, for which cranes and
 * from which tick, into out (starting "; "); else "". Returns how many. */
int it_deadman_summary(const it_event *ev, int n, char *out, size_t len);
/* The client saw `want` complete events in ev[0..n), as an assert (include <cmocka.h> first):
 * when it did not, fails naming the client and the deadman events it saw. A deadman stops
 * the crane, as it must on a real site, so an open-loop script behind it misses its target:
 * the message says so, since on a loaded machine that is the machine, not the lift. */
#define it_assert_completes(ev, n, want, client)                                                   \
    do {                                                                                           \
        const it_event *ev_ = (ev);                                                                \
        int n_ = (n), want_ = (want), got_ = it_count_events(ev_, n_, "complete");                 \
        char dm_[256];                                                                             \
        if (got_ != want_) {                                                                       \
            it_deadman_summary(ev_, n_, dm_, sizeof dm_);                                          \
            fail_msg("%s saw %d complete events, expected %d%s", (client), got_, want_, dm_);      \
        }                                                                                          \
    } while (0)

/* The offset of the first byte of s[0..n) that is not well-formed UTF-8 (RFC 3629), or -1
 * when all are. cJSON takes any bytes in a string, so the tests check this apart. */
long it_utf8_bad_offset(const char *s, size_t n);

/* A CSV file: header names and rows of numbers. */
typedef struct {
    int n_cols, n_rows;
    char (*names)[64];
    double *v; /* n_rows x n_cols */
} it_csv;

int it_csv_read(const char *path, it_csv *c);
void it_csv_free(it_csv *c);
/* Column index of a name, or -1. */
int it_csv_col(const it_csv *c, const char *name);
double it_csv_at(const it_csv *c, int row, int col);
/* The value of column col linearly interpolated at time t of column tcol (rows ascending in
 * tcol); NaN outside the rows. */
double it_csv_interp(const it_csv *c, int tcol, double t, int col);

/* The path of a file in folder dir whose name ends with suffix into out. 0, or -1 when
 * there is none or dir cannot be read. */
int it_find_file(const char *dir, const char *suffix, char *out, size_t n);
/* Replays the recording a crane-server with --data-dir data_dir wrote (the first .crec of
 * DATA/recordings) with crane-sim --replay --events events_path. Returns crane-sim's exit
 * status (0: replayed without divergence), or -1 when there is no recording. */
int it_replay_events(it_procs *ps, const char *data_dir, const char *events_path);

#endif
