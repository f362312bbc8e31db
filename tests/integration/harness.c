/*
 * harness.c: child processes, the server's seat lines, and the clients' output files for
 * the integration tests (harness.h). fork/exec rather than posix_spawn so that each child
 * can ask the kernel to kill it when the test process dies.
 */
#define _GNU_SOURCE /* prctl, mkdtemp, pipe2 */

#include "harness.h"
#include "../support/child.h"
#include "client.h"

#include <cjson/cJSON.h>

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#ifndef CRANE_BIN_DIR
#error "CRANE_BIN_DIR must be defined (the build's bin folder)"
#endif

double it_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void it_sleep(double s)
{
    if (!(s > 0))
        return;
    struct timespec ts = {(time_t)s, (long)((s - floor(s)) * 1e9)};
    while (nanosleep(&ts, &ts) != 0 && errno == EINTR)
        ;
}

void it_bin(char *out, size_t n, const char *name)
{
    snprintf(out, n, "%s/%s", CRANE_BIN_DIR, name);
}

int it_tmpdir(char *out, size_t n, const char *name)
{
    snprintf(out, n, "/tmp/crane-it-%s-XXXXXX", name);
    return mkdtemp(out) ? 0 : -1;
}

static void track(it_procs *ps, pid_t pid)
{
    if (ps->n < IT_MAX_PROCS)
        ps->pid[ps->n++] = pid;
}

static void untrack(it_procs *ps, pid_t pid)
{
    for (int i = 0; i < ps->n; i++)
        if (ps->pid[i] == pid) {
            ps->pid[i] = ps->pid[--ps->n];
            return;
        }
}

static int open_out(const char *path)
{
    return open(path ? path : "/dev/null", O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
}

/* Forks and execs argv; stdout to out_fd (or the file), stderr to the file. */
static pid_t spawn_fd(it_procs *ps, const char *const *argv, int out_fd, const char *out_path,
                      const char *err_path)
{
    pid_t parent = getpid();
    pid_t pid = fork();
    if (pid < 0)
        return -1;
    if (pid == 0) {
        child_dies_with(parent);
        int o = out_fd >= 0 ? out_fd : open_out(out_path);
        int e = open_out(err_path);
        int in = open("/dev/null", O_RDONLY);
        if (o < 0 || e < 0 || in < 0)
            _exit(127);
        dup2(in, 0);
        dup2(o, 1);
        dup2(e, 2);
        sigset_t none;
        sigemptyset(&none);
        sigprocmask(SIG_SETMASK, &none, NULL);
        execv(argv[0], (char *const *)argv);
        _exit(127);
    }
    track(ps, pid);
    return pid;
}

pid_t it_spawn(it_procs *ps, const char *const *argv, const char *out_path, const char *err_path)
{
    return spawn_fd(ps, argv, -1, out_path, err_path);
}

static int decode_status(int st)
{
    if (WIFEXITED(st))
        return WEXITSTATUS(st);
    if (WIFSIGNALED(st))
        return 128 + WTERMSIG(st);
    return -1;
}

int it_wait(it_procs *ps, pid_t pid, double timeout_s)
{
    double deadline = it_now() + timeout_s;
    for (;;) {
        int st = 0;
        pid_t r = waitpid(pid, &st, WNOHANG);
        if (r == pid) {
            untrack(ps, pid);
            return decode_status(st);
        }
        if (r < 0) {
            untrack(ps, pid);
            return -1;
        }
        if (it_now() > deadline) {
            kill(pid, SIGKILL);
            waitpid(pid, &st, 0);
            untrack(ps, pid);
            return -1;
        }
        it_sleep(0.01);
    }
}

int it_alive(pid_t pid)
{
    return it_alive_why(pid, NULL, 0);
}

int it_alive_why(pid_t pid, char *why, size_t n)
{
    int st = 0;
    pid_t r = pid > 0 ? waitpid(pid, &st, WNOHANG) : -1;
    if (r == 0)
        return 1;
    if (why && n > 0) {
        if (pid <= 0)
            snprintf(why, n, "no process (pid %d)", (int)pid);
        else if (r < 0)
            snprintf(why, n, "not a child of the test (waitpid: %s)", strerror(errno));
        else if (WIFEXITED(st))
            snprintf(why, n, "exited with status %d", WEXITSTATUS(st));
        else if (WIFSIGNALED(st))
            snprintf(why, n, "killed by signal %d (%s)", WTERMSIG(st), strsignal(WTERMSIG(st)));
        else
            snprintf(why, n, "ended (wait status %#x)", (unsigned)st);
    }
    return 0;
}

void it_term(pid_t pid)
{
    if (pid > 0)
        kill(pid, SIGTERM);
}

void it_kill(pid_t pid)
{
    if (pid > 0)
        kill(pid, SIGKILL);
}

void it_procs_kill_all(it_procs *ps)
{
    for (int i = 0; i < ps->n; i++) {
        int st;
        kill(ps->pid[i], SIGKILL);
        waitpid(ps->pid[i], &st, 0);
    }
    ps->n = 0;
}

void it_client_file(char *out, size_t n, const char *dir, const char *name, const char *ext)
{
    snprintf(out, n, "%s/%s.%s", dir, name, ext);
}

int it_client_wait(it_procs *ps, pid_t pid, const char *dir, const char *name, double timeout_s)
{
    int st = it_wait(ps, pid, timeout_s);
    if (st != 0) {
        char path[512];
        it_client_file(path, sizeof path, dir, name, "err");
        char *t = it_read_file(path, NULL);
        fprintf(stderr, "%s exited with %d:\n%s\n", name, st, t ? t : "");
        free(t);
    }
    return st;
}

pid_t it_client_join(it_procs *ps, uint16_t port, const char *code, const char *name,
                     const char *dir, const char *const *extra, double timeout_s)
{
    pid_t pid = it_client_start(ps, port, code, name, dir, extra);
    if (pid <= 0)
        return -1;
    char path[600];
    it_client_file(path, sizeof path, dir, name, "err");
    if (!it_file_wait_for(path, "joined session", timeout_s)) {
        it_file_print_tail(path, 2000);
        fprintf(stderr, "%s: no \"joined session\" within %g s\n", path, timeout_s);
        return -1;
    }
    return pid;
}

pid_t it_client_start(it_procs *ps, uint16_t port, const char *code, const char *name,
                      const char *dir, const char *const *extra)
{
    char bin[512], connect[64], ev[512], csv[512], err[512];
    it_bin(bin, sizeof bin, "crane-client");
    snprintf(connect, sizeof connect, "127.0.0.1:%u", (unsigned)port);
    it_client_file(ev, sizeof ev, dir, name, "jsonl");
    it_client_file(csv, sizeof csv, dir, name, "csv");
    it_client_file(err, sizeof err, dir, name, "err");
    const char *argv[48] = {bin,      "--headless", "--connect", connect, "--code", code,
                            "--name", name,         "--events",  ev,      "--csv",  csv};
    int n = 12;
    for (int i = 0; extra && extra[i] && n < 47; i++)
        argv[n++] = extra[i];
    argv[n] = NULL;
    return it_spawn(ps, argv, NULL, err);
}

static int parse_line(it_server *s, const char *line)
{
    unsigned port = 0;
    char addr[64];
    if (sscanf(line, "listening %63[^:]:%u", addr, &port) == 2) {
        s->port = (uint16_t)port;
        return 0;
    }
    it_seat seat;
    memset(&seat, 0, sizeof seat);
    if (strncmp(line, "seat ", 5) == 0 && s->n_seats < IT_MAX_SEATS &&
        sscanf(line, "seat %u %15s %31s %31s", &seat.session, seat.role, seat.crane, seat.code) ==
            4) {
        s->seats[s->n_seats++] = seat;
        return 0;
    }
    return strcmp(line, "ready") == 0 ? 1 : 0;
}

int it_server_start(it_procs *ps, it_server *s, const char *const *extra, const char *err_path,
                    double timeout_s)
{
    memset(s, 0, sizeof *s);
    s->out_fd = -1;
    snprintf(s->err_path, sizeof s->err_path, "%s", err_path ? err_path : "/dev/null");
    char bin[512];
    it_bin(bin, sizeof bin, "crane-server");
    const char *argv[64] = {bin, "--bind", "127.0.0.1", "--port", "0"};
    int n = 5;
    int data_dir = 0;
    for (int i = 0; extra && extra[i] && n < 62; i++) {
        data_dir |= strcmp(extra[i], "--data-dir") == 0 || strcmp(extra[i], "--no-record") == 0;
        argv[n++] = extra[i];
    }
    /* Tests that record say where; the others leave nothing in the working tree. */
    if (!data_dir)
        argv[n++] = "--no-record";
    argv[n] = NULL;
    int fds[2];
    if (pipe2(fds, O_CLOEXEC) != 0)
        return -1;
    s->pid = spawn_fd(ps, argv, fds[1], NULL, err_path);
    close(fds[1]);
    if (s->pid < 0) {
        close(fds[0]);
        return -1;
    }
    s->out_fd = fds[0];
    char line[512];
    size_t len = 0;
    double deadline = it_now() + timeout_s;
    while (it_now() < deadline) {
        struct pollfd p = {.fd = s->out_fd, .events = POLLIN};
        if (poll(&p, 1, 50) <= 0)
            continue;
        char c;
        ssize_t r = read(s->out_fd, &c, 1);
        if (r <= 0)
            return -1; /* the server exited before "ready" */
        if (c != '\n') {
            if (len + 1 < sizeof line)
                line[len++] = c;
            continue;
        }
        line[len] = '\0';
        len = 0;
        if (parse_line(s, line) == 1)
            return s->port ? 0 : -1;
    }
    return -1;
}

static int fixture_folder(it_fixture *f, const char *name)
{
    f->srv.out_fd = -1; /* no server yet: nothing for it_fixture_stop() to close */
    if (it_tmpdir(f->dir, sizeof f->dir, name) != 0) {
        fprintf(stderr, "cannot make a folder /tmp/crane-it-%s-*: %s\n", name, strerror(errno));
        return -1;
    }
    return 0;
}

int it_fixture_serve(it_fixture *f, const char *const *server_args, double timeout_s)
{
    char err[512];
    snprintf(err, sizeof err, "%s/server.err", f->dir);
    if (it_server_start(&f->ps, &f->srv, server_args, err, timeout_s) != 0) {
        fprintf(stderr, "crane-server did not start; see %s\n", err);
        return -1;
    }
    return 0;
}

int it_fixture_start(it_fixture *f, const char *name, const char *const *server_args)
{
    memset(f, 0, sizeof *f);
    if (fixture_folder(f, name) != 0)
        return -1;
    if (it_fixture_serve(f, server_args, 15.0) != 0) {
        it_fixture_stop(f);
        return -1;
    }
    return 0;
}

void it_fixture_stop(it_fixture *f)
{
    if (!f)
        return;
    it_procs_kill_all(&f->ps);
    if (f->srv.out_fd >= 0)
        close(f->srv.out_fd);
    f->srv.out_fd = -1;
    f->srv.pid = 0;
}

void *it_fixture_open(size_t size, const char *name)
{
    it_fixture *f = size >= sizeof *f ? calloc(1, size) : NULL;
    if (!f) {
        fprintf(stderr, "%s: no memory for a fixture of %zu bytes\n", name, size);
        return NULL;
    }
    if (fixture_folder(f, name) != 0) {
        free(f);
        return NULL;
    }
    return f;
}

void *it_fixture_create(size_t size, const char *name, const char *scenario_path)
{
    const char *args[] = {"--scenario", scenario_path, NULL};
    it_fixture *f = it_fixture_open(size, name);
    if (f && it_fixture_serve(f, args, 15.0) != 0) {
        it_fixture_destroy(f);
        return NULL;
    }
    return f;
}

void it_fixture_destroy(void *f)
{
    it_fixture_stop(f);
    free(f);
}

int it_fixture_teardown(void **state)
{
    it_fixture_destroy(*state);
    return 0;
}

const char *it_server_code(const it_server *s, const char *role, const char *crane)
{
    for (int i = 0; i < s->n_seats; i++)
        if (strcmp(s->seats[i].role, role) == 0 &&
            (!crane || strcmp(s->seats[i].crane, crane) == 0))
            return s->seats[i].code;
    return NULL;
}

int it_server_stop(it_procs *ps, it_server *s, double timeout_s)
{
    if (s->pid <= 0)
        return -1;
    kill(s->pid, SIGTERM);
    int r = it_wait(ps, s->pid, timeout_s);
    s->pid = 0;
    if (s->out_fd >= 0)
        close(s->out_fd);
    s->out_fd = -1;
    return r;
}

int it_write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    int ok = f && fputs(text, f) >= 0;
    if (f && fclose(f) != 0)
        ok = 0;
    if (!ok) {
        fprintf(stderr, "cannot write %s: %s\n", path, strerror(errno));
        return -1;
    }
    return 0;
}

char *it_read_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    size_t cap = 4096, n = 0;
    char *buf = malloc(cap);
    while (buf) {
        n += fread(buf + n, 1, cap - n - 1, f);
        if (feof(f) || ferror(f))
            break;
        if (n + 1 == cap) {
            char *g = realloc(buf, cap * 2);
            if (!g) {
                free(buf);
                buf = NULL;
                break;
            }
            buf = g;
            cap *= 2;
        }
    }
    fclose(f);
    if (buf) {
        buf[n] = '\0';
        if (len)
            *len = n;
    }
    return buf;
}

int it_file_wait_for(const char *path, const char *needle, double timeout_s)
{
    double deadline = it_now() + timeout_s;
    do {
        char *t = it_read_file(path, NULL);
        int found = t && strstr(t, needle);
        free(t);
        if (found)
            return 1;
        it_sleep(0.02);
    } while (it_now() < deadline);
    return 0;
}

void it_file_print_tail(const char *path, size_t max_bytes)
{
    size_t len = 0;
    char *t = it_read_file(path, &len);
    if (!t) {
        fprintf(stderr, "%s: cannot read it: %s\n", path, strerror(errno));
        return;
    }
    const char *from = len > max_bytes ? t + len - max_bytes : t;
    fprintf(stderr, "%s%s:\n%s%s", from == t ? "" : "the end of ", path, from,
            len && t[len - 1] != '\n' ? "\n" : "");
    free(t);
}

double it_file_stat(const char *path, const char *key)
{
    char *t = it_read_file(path, NULL);
    if (!t)
        return NAN;
    char pat[80];
    snprintf(pat, sizeof pat, " %s=", key);
    double v = NAN;
    const char *p = strstr(t, pat);
    if (p)
        v = strtod(p + strlen(pat), NULL);
    free(t);
    return v;
}

static void copy_str(char *out, size_t n, const cJSON *o, const char *key)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    snprintf(out, n, "%s", cJSON_IsString(v) ? v->valuestring : "");
}

int it_read_events(const char *path, it_event *out, int max)
{
    char *t = it_read_file(path, NULL);
    if (!t)
        return -1;
    int n = 0, bad = 0;
    for (char *line = strtok(t, "\n"); line && n < max; line = strtok(NULL, "\n")) {
        cJSON *o = cJSON_Parse(line);
        if (!o) {
            bad = 1;
            break;
        }
        it_event *e = &out[n++];
        memset(e, 0, sizeof *e);
        const cJSON *seq = cJSON_GetObjectItemCaseSensitive(o, "seq");
        const cJSON *tick = cJSON_GetObjectItemCaseSensitive(o, "tick");
        e->seq = cJSON_IsNumber(seq) ? (uint32_t)seq->valuedouble : 0;
        e->tick = cJSON_IsNumber(tick) ? (uint32_t)tick->valuedouble : 0;
        copy_str(e->type, sizeof e->type, o, "type");
        copy_str(e->a, sizeof e->a, o, "a");
        copy_str(e->b, sizeof e->b, o, "b");
        const cJSON *pt = cJSON_GetObjectItemCaseSensitive(o, "point");
        if (cJSON_IsArray(pt) && cJSON_GetArraySize(pt) == 3) {
            e->has_point = 1;
            for (int k = 0; k < 3; k++)
                e->point[k] = cJSON_GetArrayItem(pt, k)->valuedouble;
        }
        cJSON_Delete(o);
    }
    free(t);
    return bad ? -1 : n;
}

int it_csv_read(const char *path, it_csv *c)
{
    memset(c, 0, sizeof *c);
    char *t = it_read_file(path, NULL);
    if (!t)
        return -1;
    char *save = NULL;
    char *line = strtok_r(t, "\n", &save);
    if (!line) {
        free(t);
        return -1;
    }
    int cols = 1;
    for (const char *p = line; *p; p++)
        cols += *p == ',';
    c->n_cols = cols;
    c->names = calloc((size_t)cols, sizeof *c->names);
    int rows_cap = 1024;
    c->v = malloc(sizeof(double) * (size_t)rows_cap * (size_t)cols);
    if (!c->names || !c->v) {
        free(t);
        it_csv_free(c);
        return -1;
    }
    char *cell_save = NULL;
    int k = 0;
    for (char *cell = strtok_r(line, ",", &cell_save); cell && k < cols;
         cell = strtok_r(NULL, ",", &cell_save))
        snprintf(c->names[k++], sizeof c->names[0], "%s", cell);
    for (line = strtok_r(NULL, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
        if (c->n_rows == rows_cap) {
            rows_cap *= 2;
            double *g = realloc(c->v, sizeof(double) * (size_t)rows_cap * (size_t)cols);
            if (!g) {
                free(t);
                it_csv_free(c);
                return -1;
            }
            c->v = g;
        }
        double *row = &c->v[(size_t)c->n_rows * (size_t)cols];
        char *p = line;
        int j = 0;
        for (; j < cols; j++) {
            char *end = NULL;
            row[j] = strtod(p, &end);
            if (end == p)
                break;
            p = end;
            if (*p == ',')
                p++;
        }
        if (j == cols) /* a half-written last line is skipped */
            c->n_rows++;
    }
    free(t);
    return 0;
}

void it_csv_free(it_csv *c)
{
    free(c->names);
    free(c->v);
    memset(c, 0, sizeof *c);
}

int it_csv_col(const it_csv *c, const char *name)
{
    for (int i = 0; i < c->n_cols; i++)
        if (strcmp(c->names[i], name) == 0)
            return i;
    return -1;
}

double it_csv_at(const it_csv *c, int row, int col)
{
    if (row < 0 || row >= c->n_rows || col < 0 || col >= c->n_cols)
        return NAN;
    return c->v[(size_t)row * (size_t)c->n_cols + (size_t)col];
}

double it_csv_interp(const it_csv *c, int tcol, double t, int col)
{
    for (int r = 1; r < c->n_rows; r++) {
        double t0 = it_csv_at(c, r - 1, tcol), t1 = it_csv_at(c, r, tcol);
        if (t0 <= t && t <= t1) {
            double u = t1 > t0 ? (t - t0) / (t1 - t0) : 0;
            return it_csv_at(c, r - 1, col) + u * (it_csv_at(c, r, col) - it_csv_at(c, r - 1, col));
        }
    }
    return NAN;
}

long it_utf8_bad_offset(const char *s, size_t n)
{
    const unsigned char *p = (const unsigned char *)s;
    size_t i = 0;
    while (i < n) {
        unsigned c = p[i];
        size_t len = c < 0x80 ? 1 : (c >> 5) == 6 ? 2 : (c >> 4) == 14 ? 3 : (c >> 3) == 30 ? 4 : 0;
        if (len == 0 || i + len > n)
            return (long)i;
        uint32_t cp = len == 1 ? c : c & (0x7Fu >> len);
        for (size_t k = 1; k < len; k++) {
            if ((p[i + k] & 0xC0) != 0x80)
                return (long)i;
            cp = cp << 6 | (p[i + k] & 0x3Fu);
        }
        static const uint32_t least[5] = {0, 0, 0x80, 0x800, 0x10000}; /* no overlong forms */
        if (cp < least[len] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF))
            return (long)i;
        i += len;
    }
    return -1;
}

int it_run(it_procs *ps, const char *const *argv, const char *out_path, const char *err_path,
           double timeout_s)
{
    pid_t pid = it_spawn(ps, argv, out_path, err_path);
    if (pid <= 0)
        return -1;
    int st = it_wait(ps, pid, timeout_s);
    if (st != 0) {
        char *t = err_path ? it_read_file(err_path, NULL) : NULL;
        fprintf(stderr, "%s exited with %d:\n%s\n", argv[0], st, t ? t : "");
        free(t);
    }
    return st;
}

cl_client *it_join(uint16_t port, const char *code, const char *name, double timeout_s)
{
    cl_config cfg = {.host = "127.0.0.1", .port = port, .code = code, .name = name};
    cl_client *cl = NULL;
    char err[256];
    if (!code || cl_client_create(&cfg, &cl, err, sizeof err) != 0) {
        fprintf(stderr, "it_join: %s\n", code ? err : "no code");
        return NULL;
    }
    double deadline = it_now() + timeout_s;
    while (cl_client_state(cl) == CL_STATE_CONNECTING && it_now() < deadline)
        cl_client_service(cl, 10);
    if (cl_client_state(cl) != CL_STATE_JOINED) {
        fprintf(stderr, "it_join: %s did not join within %.0f s\n", name, timeout_s);
        cl_client_destroy(cl);
        return NULL;
    }
    return cl;
}

int it_events_agree(const it_event *const *ev, const int *end, int n, int *start, char *why,
                    size_t whylen)
{
    uint32_t common = 0;
    for (int i = 0; i < n; i++)
        if (end[i] >= 0 && ev[i][0].seq > common)
            common = ev[i][0].seq;
    for (int i = 0; i < n; i++) {
        start[i] = end[i] >= 0 ? (int)(common - ev[i][0].seq) : -1;
        if (start[i] < 0 || start[i] > end[i]) {
            snprintf(why, whylen, "client %d has no event from seq %u to its end", i,
                     (unsigned)common);
            return -1;
        }
    }
    int len = end[0] - start[0] + 1;
    for (int i = 1; i < n; i++) {
        if (end[i] - start[i] + 1 != len) {
            snprintf(why, whylen, "client %d has %d events from seq %u, client 0 has %d", i,
                     end[i] - start[i] + 1, (unsigned)common, len);
            return -1;
        }
        for (int k = 0; k < len; k++) {
            const it_event *a = &ev[0][start[0] + k], *b = &ev[i][start[i] + k];
            if (a->seq != b->seq || a->tick != b->tick || strcmp(a->type, b->type) != 0 ||
                strcmp(a->a, b->a) != 0 || strcmp(a->b, b->b) != 0) {
                snprintf(why, whylen,
                         "event %d from seq %u: client 0 has seq %u tick %u %s %s %s, client %d "
                         "seq %u tick %u %s %s %s",
                         k, (unsigned)common, (unsigned)a->seq, (unsigned)a->tick, a->type, a->a,
                         a->b, i, (unsigned)b->seq, (unsigned)b->tick, b->type, b->a, b->b);
                return -1;
            }
        }
    }
    return len;
}

int it_count_events(const it_event *ev, int n, const char *type)
{
    int k = 0;
    for (int i = 0; i < n; i++)
        k += strcmp(ev[i].type, type) == 0;
    return k;
}

int it_deadman_summary(const it_event *ev, int n, char *out, size_t len)
{
    int k = 0;
    size_t at = 0;
    out[0] = '\0';
    for (int i = 0; i < n; i++) {
        if (strcmp(ev[i].type, "deadman") != 0)
            continue;
        if (k++ == 0)
            at = (size_t)snprintf(out, len, "; the deadman released %s's levers at tick %u",
                                  ev[i].a, (unsigned)ev[i].tick);
    }
    if (k > 1 && at < len)
        snprintf(out + at, len - at, " and %d times more", k - 1);
    if (k > 0) {
        size_t l = strlen(out);
        snprintf(out + l, len - l,
                 " (the operator's input stopped past its lead and the 250 ms grace: on a "
                 "loaded machine, a bot or a proxy in front of it not run for about 0.45 s "
                 "at 1x)");
    }
    return k;
}

int it_find_file(const char *dir, const char *suffix, char *out, size_t n)
{
    DIR *d = opendir(dir);
    if (!d)
        return -1;
    int found = -1;
    size_t ls = strlen(suffix);
    for (struct dirent *e; found < 0 && (e = readdir(d));) {
        size_t l = strlen(e->d_name);
        if (l > ls && strcmp(e->d_name + l - ls, suffix) == 0) {
            snprintf(out, n, "%s/%s", dir, e->d_name);
            found = 0;
        }
    }
    closedir(d);
    return found;
}

int it_replay_events(it_procs *ps, const char *data_dir, const char *events_path)
{
    char dir[512], rec[800], sim[512];
    snprintf(dir, sizeof dir, "%s/recordings", data_dir);
    if (it_find_file(dir, ".crec", rec, sizeof rec) != 0)
        return -1;
    it_bin(sim, sizeof sim, "crane-sim");
    const char *argv[] = {sim, "--replay", rec, "--events", events_path, NULL};
    return it_run(ps, argv, NULL, NULL, 120);
}
