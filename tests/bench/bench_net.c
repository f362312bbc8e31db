/*
 * bench_net: the network figures of `make bench` (docs/benchmarks.md), measured against a
 * real crane-server on loopback:
 *   1. sessions per core: N sessions at a 60 Hz tick, 3 bots each (an operator moving its
 *      levers, two signal persons at --snapshot-hz 30), every bot a cl_client serviced in
 *      one loop of this one process; the server pinned to CPU 0, this process to CPU 1.
 *      Operators are serviced on every pass (they send input at 60 Hz); a viewer when its
 *      socket is readable (epoll) or 100 ms after it was last serviced, as a client with
 *      its own poll loop would, so that one generator core carries about 1,250 bots.
 *      N steps up, each trial on a fresh server, until the server reports a late tick (one
 *      run more than one period after it was due) or the generator cannot keep up; the
 *      largest passing N is then run again for BENCH_NET_SECONDS (default 300).
 *   2. server overhead: server CPU per session-second (from that final run) / crane-sim CPU
 *      per simulated second on the s0 scenario and script (wait4 rusage of the child); and
 *      the datagram floor, what that run's datagrams alone cost a bare process on CPU 0.
 *   3. operator input -> first snapshot reflecting it, p50/p99/max over many lever flips.
 *   4. wire bytes per second per client, idle and moving, through a counting UDP relay in
 *      this process (exact datagram and byte counts; + 28 bytes IPv4+UDP per datagram).
 * It prints; it fails (exit 1) only when something does not run at all.
 *
 * usage: bench_net BIN_DIR SCENARIO_DIR
 * environment: BENCH_NET_SECONDS (final run, 300), BENCH_NET_SEARCH_SECONDS (each search
 * trial, 20), BENCH_NET_STEPS (comma list of N, "50,100,150,200,250,300,350,400,500,600,800,1000"),
 * BENCH_NET_SAMPLES (latency samples, 300), BENCH_NET_BW_SECONDS (each bandwidth phase, 20),
 * BENCH_NET_ONLY (a subset of "load,latency,bandwidth"), BENCH_NET_RT (the server's SCHED_FIFO
 * priority, 10; 0 for normal priority).
 */
#define _GNU_SOURCE /* sched_setaffinity, CPU_SET */
#include "bench_udp.h"
#include "client.h"
#include "../support/child.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <netinet/in.h>
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/epoll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#define SERVER_CPU 0
#define BENCH_CPU 1
#define TICK_HZ 60
#define VIEWER_HZ 30
#define IPV4_UDP_HEADER 28 /* 20 bytes IPv4 + 8 bytes UDP per datagram */

static const char *bin_dir, *scn_dir;

static double mono(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double self_cpu(void)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec +
           (double)ru.ru_stime.tv_sec + 1e-6 * (double)ru.ru_stime.tv_usec;
}

static double ru_cpu(const struct rusage *ru)
{
    return (double)ru->ru_utime.tv_sec + 1e-6 * (double)ru->ru_utime.tv_usec +
           (double)ru->ru_stime.tv_sec + 1e-6 * (double)ru->ru_stime.tv_usec;
}

static void sleep_s(double s)
{
    if (s <= 0)
        return;
    struct timespec ts = {(time_t)s, (long)((s - (double)(time_t)s) * 1e9)};
    nanosleep(&ts, NULL);
}

/* The server runs as a tick-critical game server is deployed: pinned to its core, and at
 * real-time priority (SCHED_FIFO, BENCH_NET_RT, default 10; 0 leaves it at normal priority),
 * so that the shell, kernel workers and other processes on that core wait for the end of a
 * tick instead of preempting it. They still run whenever the server sleeps between ticks,
 * and the kernel's real-time throttling keeps 5 % of the core for them in any case. Set in
 * main() after a check that this process may use the policy at all; crane-sim's baseline
 * runs the same way. */
static int rt_priority;

static void set_rt(void)
{
    if (rt_priority <= 0)
        return;
    struct sched_param sp = {.sched_priority = rt_priority};
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
        fprintf(stderr, "bench_net: cannot use SCHED_FIFO: %s\n", strerror(errno));
}

/* rt_priority from BENCH_NET_RT if this process may use SCHED_FIFO (tried on itself and
 * undone at once), else 0; writes what the server will run at into `what`. */
static void choose_rt(char *what, size_t size)
{
    const char *v = getenv("BENCH_NET_RT");
    int want = v && *v ? atoi(v) : 10;
    int lo = sched_get_priority_min(SCHED_FIFO), hi = sched_get_priority_max(SCHED_FIFO);
    if (want <= 0) {
        snprintf(what, size, "normal priority (BENCH_NET_RT=0)");
        return;
    }
    if (want < lo || want > hi) {
        snprintf(what, size, "normal priority (BENCH_NET_RT=%d is outside %d..%d)", want, lo, hi);
        return;
    }
    struct sched_param sp = {.sched_priority = want}, normal = {.sched_priority = 0};
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
        snprintf(what, size, "normal priority (SCHED_FIFO not permitted: %s)", strerror(errno));
        return;
    }
    sched_setscheduler(0, SCHED_OTHER, &normal);
    rt_priority = want;
    snprintf(what, size, "SCHED_FIFO priority %d", want);
}

static void pin(pid_t pid, int cpu)
{
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    if (sched_setaffinity(pid, sizeof set, &set) != 0)
        fprintf(stderr, "bench_net: cannot pin to CPU %d: %s\n", cpu, strerror(errno));
}

/* fork() for a child that works where the server does: it dies with this process, runs on
 * SERVER_CPU and at the server's priority. Returns as fork() does. */
static pid_t fork_on_server_cpu(void)
{
    pid_t parent = getpid();
    pid_t pid = fork();
    if (pid == 0) {
        child_dies_with(parent);
        pin(0, SERVER_CPU);
        set_rt();
    }
    return pid;
}

/* Busy seconds of CPU 0 and CPU 1 from /proc/stat (everything but idle and iowait): with
 * the server's and the generator's own CPU this says how much other processes took. */
static void cpu_busy(double busy[2])
{
    busy[0] = busy[1] = 0;
    FILE *f = fopen("/proc/stat", "r");
    if (!f)
        return;
    char line[512];
    double hz = (double)sysconf(_SC_CLK_TCK);
    while (fgets(line, sizeof line, f)) {
        int cpu;
        unsigned long long v[8] = {0};
        if (sscanf(line, "cpu%d %llu %llu %llu %llu %llu %llu %llu %llu", &cpu, &v[0], &v[1], &v[2],
                   &v[3], &v[4], &v[5], &v[6], &v[7]) == 9 &&
            cpu >= 0 && cpu < 2)
            busy[cpu] = (double)(v[0] + v[1] + v[2] + v[5] + v[6] + v[7]) / hz;
    }
    fclose(f);
}

static double env_num(const char *name, double def)
{
    const char *v = getenv(name);
    return v && *v ? atof(v) : def;
}

static int only(const char *what)
{
    const char *v = getenv("BENCH_NET_ONLY");
    return !v || !*v || strstr(v, what) != NULL;
}

/* ------------------------------------------------------------------------------------------
 * The server under test: a child process on CPU 0, stdout read up to "ready", stderr to a
 * log file whose "stats" lines (crane-server --stats 1) are parsed afterwards.
 */
typedef struct {
    char role[16];
    char code[20];
    int session;
} seat;

typedef struct {
    pid_t pid;
    int port;
    char log[256];
    int n_seats;
    seat *seats;
} server_proc;

typedef struct {
    double t, late_max_ms, tick_ms_avg, tick_ms_max, cpu_s;
    unsigned long long ticks, late, skipped, sent_bytes, sent_packets, recv_bytes, recv_packets;
    int sessions, clients;
    long long udp_drops;  /* datagrams the kernel dropped at the server's socket; -1 unknown */
    double offcpu_ms_max; /* the loop kept off its CPU inside one callback, most in the line */
} srv_stats;

/* 1: the servers started from now on run with --udp-batch off (the baseline of part 1). */
static int udp_batch_off;

/* Where the server records, "" for --no-record. */
static char record_dir[256];
/* The sessions-per-core figure of the load search (0 before it ran, or when it failed). */
static int final_n;

static int server_start(server_proc *sp, int n_sessions, const char *scn_path, double snap_hz)
{
    static int n_started;
    memset(sp, 0, sizeof *sp);
    /* One log per server, kept: a failed trial's "tick overrun" lines say when it stalled. */
    snprintf(sp->log, sizeof sp->log, "/tmp/bench_net_%d_%02d_server.log", (int)getpid(),
             ++n_started);
    int n_args = 25 + 2 * n_sessions;
    char **argv = calloc((size_t)n_args, sizeof *argv);
    char exe[512], clients[16], sessions[16], hz[16];
    snprintf(exe, sizeof exe, "%s/crane-server", bin_dir);
    int mc = 3 * n_sessions + 16;
    snprintf(clients, sizeof clients, "%d", mc > 4095 ? 4095 : mc);
    snprintf(sessions, sizeof sessions, "%d", n_sessions);
    snprintf(hz, sizeof hz, "%g", snap_hz);
    int k = 0;
    const char *fixed[] = {exe,         "--port",
                           "0",         "--bind",
                           "127.0.0.1", "--tick",
                           "60",        "--snapshot-hz",
                           hz,          "--max-sessions",
                           sessions,    "--max-clients",
                           clients,     "--max-per-address",
                           "4095",      "--rate-limit",
                           "0",         "--stats",
                           "1"};
    for (size_t i = 0; i < sizeof fixed / sizeof fixed[0]; i++)
        argv[k++] = (char *)fixed[i];
    if (udp_batch_off) {
        argv[k++] = "--udp-batch";
        argv[k++] = "off";
    }
    /* The load runs measure the server without its recorder unless a data directory is
     * given (the recorder's cost is measured as on / off at the same load). */
    if (record_dir[0]) {
        argv[k++] = "--data-dir";
        argv[k++] = record_dir;
        /* the debriefs' re-simulations after a run would load the next one */
        argv[k++] = "--no-debrief";
    } else {
        argv[k++] = "--no-record";
    }
    for (int i = 0; i < n_sessions; i++) {
        argv[k++] = "--scenario";
        argv[k++] = (char *)scn_path;
    }
    argv[k] = NULL;
    int out[2];
    if (pipe(out) != 0) {
        free(argv);
        return -1;
    }
    pid_t pid = fork_on_server_cpu();
    if (pid == 0) {
        int fd = open(sp->log, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        dup2(out[1], 1);
        if (fd >= 0)
            dup2(fd, 2);
        close(out[0]);
        execv(exe, argv);
        _exit(127);
    }
    free(argv);
    close(out[1]);
    if (pid < 0)
        return -1;
    sp->pid = pid;
    sp->seats = calloc((size_t)(6 * n_sessions + 8), sizeof *sp->seats);
    FILE *f = fdopen(out[0], "r");
    char line[256];
    int ready = 0;
    while (f && fgets(line, sizeof line, f)) {
        seat st;
        char crane[32];
        if (strncmp(line, "listening ", 10) == 0) {
            const char *colon = strrchr(line, ':');
            sp->port = colon ? atoi(colon + 1) : 0;
        } else if (sscanf(line, "seat %d %15s %31s %19s", &st.session, st.role, crane, st.code) ==
                   4) {
            sp->seats[sp->n_seats++] = st;
        } else if (strncmp(line, "ready", 5) == 0) {
            ready = 1;
            break;
        }
    }
    if (f)
        fclose(f); /* nothing more comes on stdout */
    if (!ready || sp->port == 0) {
        fprintf(stderr, "bench_net: crane-server did not start (log %s)\n", sp->log);
        kill(pid, SIGKILL);
        waitpid(pid, NULL, 0);
        return -1;
    }
    return 0;
}

/* The code of a role's seat in a session, or NULL. */
static const char *server_code(const server_proc *sp, int session, const char *role)
{
    for (int i = 0; i < sp->n_seats; i++)
        if (sp->seats[i].session == session && strcmp(sp->seats[i].role, role) == 0)
            return sp->seats[i].code;
    return NULL;
}

/* SIGINT, then waits (at most 10 s, then SIGKILL); returns the child's CPU seconds. */
static double server_stop(server_proc *sp)
{
    struct rusage ru;
    memset(&ru, 0, sizeof ru);
    kill(sp->pid, SIGINT);
    double until = mono() + 10;
    int status;
    while (wait4(sp->pid, &status, WNOHANG, &ru) == 0) {
        if (mono() > until) {
            kill(sp->pid, SIGKILL);
            wait4(sp->pid, &status, 0, &ru);
            break;
        }
        sleep_s(0.01);
    }
    free(sp->seats);
    sp->seats = NULL;
    return ru_cpu(&ru);
}

static int parse_stats(const char *line, srv_stats *s)
{
    const char *d = strstr(line, " udp_drops=");
    s->udp_drops = d ? atoll(d + strlen(" udp_drops=")) : -1;
    const char *o = strstr(line, " offcpu_ms_max=");
    s->offcpu_ms_max = o ? atof(o + strlen(" offcpu_ms_max=")) : 0;
    return sscanf(line,
                  "stats t=%lf ticks=%llu late=%llu skipped=%llu late_max_ms=%lf tick_ms_avg=%lf "
                  "tick_ms_max=%lf cpu_s=%lf sent_bytes=%llu sent_packets=%llu recv_bytes=%llu "
                  "recv_packets=%llu sessions=%d clients=%d",
                  &s->t, &s->ticks, &s->late, &s->skipped, &s->late_max_ms, &s->tick_ms_avg,
                  &s->tick_ms_max, &s->cpu_s, &s->sent_bytes, &s->sent_packets, &s->recv_bytes,
                  &s->recv_packets, &s->sessions, &s->clients) == 14
               ? 0
               : -1;
}

/* Over the stats lines with t in (after, newest]: the largest per-line maxima, and the late
 * ticks of the lines in which the loop was kept off its CPU for more than a tick period
 * (offcpu_ms_max, docs/server.md) inside one timer callback. */
typedef struct {
    double late_max, tick_max, offcpu_max;
    unsigned long long late_offcpu;
} stats_span;

/* The newest stats line with t > after (or the newest at all when after < 0) into *out, and
 * the span of the lines with t in (after, that line] into *span (may be NULL). Returns 0, or
 * -1 when there is none. */
static int server_stats(const server_proc *sp, double after, srv_stats *out, stats_span *span)
{
    FILE *f = fopen(sp->log, "r");
    if (!f)
        return -1;
    char line[768];
    int found = 0;
    stats_span sp_ = {0};
    unsigned long long prev_late = 0;
    while (fgets(line, sizeof line, f)) {
        srv_stats s;
        if (strncmp(line, "stats ", 6) != 0 || parse_stats(line, &s) != 0)
            continue;
        unsigned long long new_late = s.late - prev_late;
        prev_late = s.late;
        if (s.t <= after)
            continue;
        *out = s;
        found = 1;
        sp_.late_max = fmax(sp_.late_max, s.late_max_ms);
        sp_.tick_max = fmax(sp_.tick_max, s.tick_ms_max);
        sp_.offcpu_max = fmax(sp_.offcpu_max, s.offcpu_ms_max);
        if (s.offcpu_ms_max > 1000.0 / TICK_HZ)
            sp_.late_offcpu += new_late;
    }
    fclose(f);
    if (span)
        *span = sp_;
    return found ? 0 : -1;
}

/* Waits (at most 5 s) for a stats line newer than `after`. */
static int server_stats_fresh(const server_proc *sp, double after, srv_stats *out)
{
    double until = mono() + 5;
    while (mono() < until) {
        if (server_stats(sp, after, out, NULL) == 0)
            return 0;
        sleep_s(0.05);
    }
    return -1;
}

/* ------------------------------------------------------------------------------------------
 * Bots.
 */
typedef struct {
    cl_client *cl;
    int op;
    double phase;
    double serviced_at; /* when last serviced (mono()): viewers wait for it */
    uint64_t snaps0, inputs0;
} bot;

#define VIEWER_IDLE_SERVICE_S 0.1 /* a viewer with nothing to read is serviced this often */
/* An operator is serviced when a snapshot arrives (at the tick rate) and at least this often,
 * so its inputs go out at the tick rate even when snapshots are late. */
#define OPERATOR_IDLE_SERVICE_S (1.0 / TICK_HZ)

/* Slow, continuous motion of every axis of the operator's crane (never at a stop), with the
 * hoist kept small so the load stays near where it started. */
static double bot_lever(const crane_def *cd, int a, double t, double phase)
{
    double amp = cd->axes[a].kind == AXIS_HOIST ? 0.2 : 0.5;
    return amp * sin(0.6 * t + phase + 1.3 * a);
}

static void bot_drive(bot *b, double now)
{
    const scenario *s = cl_client_scenario(b->cl);
    const cl_welcome *w = cl_client_welcome(b->cl);
    if (!s || !w || w->crane < 0)
        return;
    crane_input in;
    memset(&in, 0, sizeof in);
    const crane_def *cd = &s->cranes[w->crane];
    for (int a = 0; a < cd->n_axes; a++)
        in.lever[a] = bot_lever(cd, a, now, b->phase);
    cl_client_set_input(b->cl, &in);
}

static int bot_create(bot *b, int port, const char *code, int op, double phase, double input_hz)
{
    char err[256];
    memset(b, 0, sizeof *b);
    b->op = op;
    b->phase = phase;
    int r = cl_client_create(&(cl_config){.host = "127.0.0.1",
                                          .port = (uint16_t)port,
                                          .code = code,
                                          .name = op ? "bench-op" : "bench-view",
                                          .input_hz = input_hz,
                                          .welcome_timeout_s = 30,
                                          .snapshot_timeout_s = 10},
                             &b->cl, err, sizeof err);
    if (r != 0)
        fprintf(stderr, "bench_net: client: %s\n", err);
    return r;
}

static void drain_events(cl_client *cl)
{
    msg_event e;
    while (cl_client_next_event(cl, &e) == 1) {
    }
}

/* ------------------------------------------------------------------------------------------
 * 1. Load trial.
 */
typedef struct {
    int n, ok, generator_limited, joined, lost;
    double seconds, server_cpu, gen_cpu, loop_hz;
    double op_snap_ratio, view_snap_ratio, input_ratio;
    unsigned long long late, skipped;
    long long udp_drops;            /* at the server's socket, during the measurement; -1 unknown */
    double offcpu_max_ms;           /* longest the loop was kept off its CPU in a callback */
    unsigned long long late_offcpu; /* late ticks in seconds with offcpu above a tick period */
    double late_max_ms, tick_ms_avg, tick_ms_max;
    double down_Bps_client, up_Bps_client; /* server side, with 28 B per datagram */
    double sent_pps, recv_pps;             /* the server's datagrams per second, out and in */
    double sent_bytes_avg, recv_bytes_avg; /* UDP payload bytes per datagram */
    double other[2]; /* CPU 0 and 1 used by other processes (fraction of a core) */
    int disturbed;   /* other > 10 % on either CPU: the machine was not ours */
    char log[256];
} load_result;

#define EPOLL_BATCH 256

static void service_bot(bot *b, double now)
{
    if (b->op)
        bot_drive(b, now);
    cl_client_service(b->cl, 0);
    drain_events(b->cl);
    b->serviced_at = now;
}

#define MAX_TRIAL_SERVERS 2

/* One load trial: n sessions with 3 bots each, on n_servers servers at once (n / n_servers
 * each, record_dirs[k] the data directory of server k or "" for --no-record; NULL: all as
 * the global record_dir). The servers run on the same CPU at the same time, so a drift of
 * the machine's speed reaches them alike. cpu_each (may be NULL) gets each server's CPU
 * (fraction of a core); res->server_cpu is their sum. */
static int load_trial_on(int n_servers, int n, double seconds, const char *scn_path,
                         const char *const *record_dirs, load_result *res, double *cpu_each)
{
    memset(res, 0, sizeof *res);
    res->n = n;
    server_proc sps[MAX_TRIAL_SERVERS];
    int n_sp = 0, per = n / n_servers;
    char saved_dir[sizeof record_dir];
    snprintf(saved_dir, sizeof saved_dir, "%s", record_dir);
    for (; n_sp < n_servers; n_sp++) {
        if (record_dirs)
            snprintf(record_dir, sizeof record_dir, "%s", record_dirs[n_sp]);
        int rc = server_start(&sps[n_sp], per, scn_path, VIEWER_HZ);
        snprintf(record_dir, sizeof record_dir, "%s", saved_dir);
        if (rc != 0) {
            for (int k = 0; k < n_sp; k++)
                server_stop(&sps[k]);
            return -1;
        }
    }
    server_proc *sp = &sps[0];
    snprintf(res->log, sizeof res->log, "%s", sp->log);
    int n_bots = 3 * per * n_servers;
    int ep = -1;
    bot *bots = calloc((size_t)n_bots, sizeof *bots);
    int created = 0;
    const double loop_period = 1.0 / 120.0;
    double t_start = mono();
    /* Join, 20 bots per pass so the handshakes (each welcome carries the scenario) spread. */
    double join_deadline = t_start + 60;
    int joined = 0;
    while (mono() < join_deadline) {
        for (int k = 0; k < 20 && created < n_bots; k++, created++) {
            const server_proc *to = &sps[created / (3 * per)];
            int s = (created % (3 * per)) / 3 + 1;
            int op = created % 3 == 0;
            const char *code = server_code(to, s, op ? "operator" : "signal");
            if (!code || bot_create(&bots[created], to->port, code, op, 0.37 * created, 0) != 0)
                goto fail;
        }
        double t0 = mono();
        joined = 0;
        for (int i = 0; i < created; i++) {
            cl_client_service(bots[i].cl, 0);
            drain_events(bots[i].cl);
            if (bots[i].op)
                bot_drive(&bots[i], t0);
            joined += cl_client_state(bots[i].cl) == CL_STATE_JOINED;
        }
        if (created == n_bots && joined == n_bots)
            break;
        sleep_s(loop_period - (mono() - t0));
    }
    res->joined = joined;
    if (joined < n_bots) {
        fprintf(stderr, "bench_net: N=%d: only %d of %d bots joined\n", n, joined, n_bots);
    }
    /* From here on a bot is serviced when its socket is readable, and sockets are read only
     * then (bench_udp.h); besides, operators at least every OPERATOR_IDLE_SERVICE_S and
     * viewers every VIEWER_IDLE_SERVICE_S, for ENet's timers. */
    ep = epoll_create1(0);
    if (ep < 0) {
        perror("bench_net: epoll_create1");
        goto fail;
    }
    struct epoll_event evs[EPOLL_BATCH];
    for (int i = 0; i < n_bots; i++) {
        int fd = cl_client_socket(bots[i].cl);
        if (fd < 0)
            continue;
        struct epoll_event ev = {.events = EPOLLIN, .data.u32 = (uint32_t)i};
        if (epoll_ctl(ep, EPOLL_CTL_ADD, fd, &ev) != 0) {
            perror("bench_net: epoll_ctl");
            goto fail;
        }
        if (bench_udp_watch(fd) != 0) {
            fprintf(stderr, "bench_net: bench_udp_watch: fd %d out of range or no memory\n", fd);
            goto fail;
        }
    }
    /* Warm up 3 s, then measure between two stats lines of the server. */
    double phase_end = mono() + 3;
    srv_stats as[MAX_TRIAL_SERVERS], bs[MAX_TRIAL_SERVERS];
    srv_stats *a = &as[0], *b = &bs[0];
    int measuring = 0;
    double t_meas = 0, cpu0 = 0, busy0[2] = {0, 0}, busy1[2];
    uint64_t passes = 0;
    for (;;) {
        double t0 = mono();
        if (!measuring && t0 >= phase_end) {
            /* The newest line is at most 1 s old; the period is the server's t between two
             * lines. */
            for (int k = 0; k < n_sp; k++)
                if (server_stats(&sps[k], -1, &as[k], NULL) != 0)
                    goto fail;
            measuring = 1;
            t_meas = t0;
            cpu0 = self_cpu();
            cpu_busy(busy0);
            passes = 0;
            for (int i = 0; i < n_bots; i++) {
                const cl_stats *st = cl_client_stats(bots[i].cl);
                bots[i].snaps0 = st->snapshots;
                bots[i].inputs0 = st->inputs_sent;
            }
            phase_end = t0 + seconds;
        } else if (measuring && t0 >= phase_end) {
            break;
        }
        for (int i = 0; i < n_bots; i++) {
            double idle = bots[i].op ? OPERATOR_IDLE_SERVICE_S : VIEWER_IDLE_SERVICE_S;
            if (t0 - bots[i].serviced_at >= idle)
                service_bot(&bots[i], t0);
        }
        /* The viewers with datagrams waiting, until the next pass is due. */
        for (;;) {
            double left = loop_period - (mono() - t0);
            if (left <= 0)
                break;
            int k = epoll_wait(ep, evs, EPOLL_BATCH, (int)ceil(left * 1000.0));
            double now = mono();
            for (int e = 0; e < k; e++) {
                bot *bt = &bots[evs[e].data.u32];
                bench_udp_readable(cl_client_socket(bt->cl));
                service_bot(bt, now);
            }
        }
        passes++;
    }
    double wall = mono() - t_meas;
    res->gen_cpu = (self_cpu() - cpu0) / wall;
    cpu_busy(busy1);
    res->loop_hz = (double)passes / wall;
    stats_span span, span_k;
    for (int k = 0; k < n_sp; k++)
        if (server_stats_fresh(&sps[k], as[k].t + seconds - 0.5, &bs[k]) != 0 ||
            server_stats(&sps[k], as[k].t, &bs[k], k ? &span_k : &span) != 0)
            goto fail;
    res->server_cpu = 0;
    for (int k = 0; k < n_sp; k++) {
        double cpu = (bs[k].cpu_s - as[k].cpu_s) / (bs[k].t - as[k].t);
        if (cpu_each)
            cpu_each[k] = cpu;
        res->server_cpu += cpu;
        if (k > 0) { /* the second server's ticks count as the first's */
            res->late += bs[k].late - as[k].late;
            res->skipped += bs[k].skipped - as[k].skipped;
        }
    }
    double dt = b->t - a->t;
    res->seconds = dt;
    res->late += b->late - a->late;
    res->skipped += b->skipped - a->skipped;
    res->udp_drops = a->udp_drops >= 0 && b->udp_drops >= 0 ? b->udp_drops - a->udp_drops : -1;
    res->late_max_ms = span.late_max;
    res->tick_ms_max = span.tick_max;
    res->offcpu_max_ms = span.offcpu_max;
    res->late_offcpu = span.late_offcpu;
    res->tick_ms_avg = b->ticks > a->ticks ? (b->tick_ms_avg * (double)b->ticks -
                                               a->tick_ms_avg * (double)a->ticks) /
                                                  (double)(b->ticks - a->ticks)
                                            : 0;
    res->other[0] = fmax(0, (busy1[0] - busy0[0]) / wall - res->server_cpu);
    res->other[1] = fmax(0, (busy1[1] - busy0[1]) / wall - res->gen_cpu);
    res->disturbed = res->other[0] > 0.10 || res->other[1] > 0.10;
    double clients = n_bots;
    clients /= n_sp; /* the traffic figures are the first server's */
    res->down_Bps_client = ((double)(b->sent_bytes - a->sent_bytes) +
                            IPV4_UDP_HEADER * (double)(b->sent_packets - a->sent_packets)) /
                           dt / clients;
    res->up_Bps_client = ((double)(b->recv_bytes - a->recv_bytes) +
                          IPV4_UDP_HEADER * (double)(b->recv_packets - a->recv_packets)) /
                         dt / clients;
    double sent_n = (double)(b->sent_packets - a->sent_packets);
    double recv_n = (double)(b->recv_packets - a->recv_packets);
    res->sent_pps = sent_n / dt;
    res->recv_pps = recv_n / dt;
    res->sent_bytes_avg = sent_n > 0 ? (double)(b->sent_bytes - a->sent_bytes) / sent_n : 0;
    res->recv_bytes_avg = recv_n > 0 ? (double)(b->recv_bytes - a->recv_bytes) / recv_n : 0;
    double op_snaps = 0, view_snaps = 0, inputs = 0;
    int lost = 0;
    for (int i = 0; i < n_bots; i++) {
        const cl_stats *st = cl_client_stats(bots[i].cl);
        if (cl_client_state(bots[i].cl) != CL_STATE_JOINED)
            lost++;
        if (bots[i].op) {
            op_snaps += (double)(st->snapshots - bots[i].snaps0);
            inputs += (double)(st->inputs_sent - bots[i].inputs0);
        } else {
            view_snaps += (double)(st->snapshots - bots[i].snaps0);
        }
    }
    res->lost = lost + (n_bots - joined);
    int n_run = per * n_sp;
    res->op_snap_ratio = op_snaps / (n_run * TICK_HZ * wall);
    res->view_snap_ratio = view_snaps / (2.0 * n_run * VIEWER_HZ * wall);
    res->input_ratio = inputs / (n_run * TICK_HZ * wall);
    int delivered = res->op_snap_ratio >= 0.95 && res->view_snap_ratio >= 0.95 &&
                    res->input_ratio >= 0.95 && res->lost == 0;
    res->ok = res->late == 0 && res->skipped == 0 && res->udp_drops <= 0 && delivered;
    res->generator_limited = !delivered && (res->gen_cpu >= 0.9 || res->loop_hz < 100);
    close(ep);
    bench_udp_reset();
    for (int i = 0; i < n_bots; i++)
        cl_client_destroy(bots[i].cl);
    free(bots);
    for (int k = 0; k < n_sp; k++)
        server_stop(&sps[k]);
    return 0;
fail:
    bench_udp_reset();
    if (ep >= 0)
        close(ep);
    for (int i = 0; i < created; i++)
        cl_client_destroy(bots[i].cl);
    free(bots);
    for (int k = 0; k < n_sp; k++)
        server_stop(&sps[k]);
    return -1;
}

static int load_trial(int n, double seconds, const char *scn_path, load_result *res)
{
    return load_trial_on(1, n, seconds, scn_path, NULL, res, NULL);
}

static void print_trial(const load_result *r)
{
    if (!r->ok && (r->late || r->skipped))
        printf("  (the server's stderr, with its per-second stats lines, is in %s)\n", r->log);
    printf("  N=%4d sessions (%4d bots) %5.1f s: server late ticks %llu (%llu in seconds when "
           "it was kept off its CPU for more than a tick, longest %.1f ms), skipped %llu, late "
           "max %.2f ms, tick work avg %.3f ms max %.3f ms, server CPU %.0f %% of a core, "
           "generator CPU %.0f %% (loop %.0f Hz), delivered snapshots op %.1f %% viewer %.1f "
           "%%, inputs %.1f %%, bots lost %d, datagrams dropped at the server's socket %lld; "
           "other processes CPU0 %.0f %% CPU1 %.0f %%%s -> %s\n",
           r->n, 3 * r->n, r->seconds, r->late, r->late_offcpu, r->offcpu_max_ms, r->skipped,
           r->late_max_ms, r->tick_ms_avg, r->tick_ms_max, 100 * r->server_cpu, 100 * r->gen_cpu,
           r->loop_hz, 100 * r->op_snap_ratio, 100 * r->view_snap_ratio, 100 * r->input_ratio,
           r->lost, r->udp_drops, 100 * r->other[0], 100 * r->other[1],
           r->disturbed ? " (DISTURBED)" : "",
           r->ok                  ? "pass"
           : r->generator_limited ? "FAIL (generator-limited)"
                                  : "FAIL");
    fflush(stdout);
}

/* ------------------------------------------------------------------------------------------
 * The datagram floor: what the final load run's datagrams alone cost a process on the
 * server's CPU, with no ENet, no protocol and no simulation. A child on CPU 0 (at the
 * server's priority) sends, on a 60 Hz tick, as many datagrams of the server's average size
 * as the server sent, from one socket with sendmmsg() in batches of 256 (as sv_udp.c) to 3N
 * sockets of this process, and reads with recvmmsg() the datagrams this process sends it at
 * the rate the server received them. This process reads its sockets as the generator does,
 * waking from epoll, so the child pays the same wake-ups. The child's CPU per session-second
 * is a floor under the server's for that traffic on this machine.
 */
#define FLOOR_BATCH 256
#define FLOOR_READ 64 /* datagrams per recvmmsg() */

/* Reads fd until it is empty (a recvmmsg() that returns fewer than FLOOR_READ). */
static void floor_drain(int fd)
{
    static uint8_t bufs[FLOOR_READ][1500];
    struct mmsghdr m[FLOOR_READ];
    struct iovec iov[FLOOR_READ];
    do {
        memset(m, 0, sizeof m);
        for (int i = 0; i < FLOOR_READ; i++) {
            iov[i].iov_base = bufs[i];
            iov[i].iov_len = sizeof bufs[i];
            m[i].msg_hdr.msg_iov = &iov[i];
            m[i].msg_hdr.msg_iovlen = 1;
        }
    } while (recvmmsg(fd, m, FLOOR_READ, MSG_DONTWAIT, NULL) == FLOOR_READ);
}

/* Does not return: _exit(0), or 3 when a send came up short. */
static void floor_child(int fd, const struct sockaddr_in *dst, int n_dst, double out_per_tick,
                        size_t out_len, double seconds)
{
    static uint8_t payload[1500];
    struct mmsghdr out[FLOOR_BATCH];
    struct iovec out_iov[FLOOR_BATCH];
    memset(payload, 0x5a, sizeof payload);
    for (int i = 0; i < FLOOR_BATCH; i++) {
        out_iov[i].iov_base = payload;
        out_iov[i].iov_len = out_len;
    }
    double period = 1.0 / TICK_HZ, t0 = mono(), owed = 0;
    long tick = 0;
    int next_dst = 0, short_sent = 0;
    while (mono() - t0 < seconds) {
        owed += out_per_tick;
        int n = (int)owed;
        owed -= n;
        while (n > 0) {
            int k = n < FLOOR_BATCH ? n : FLOOR_BATCH;
            memset(out, 0, sizeof out[0] * (size_t)k);
            for (int i = 0; i < k; i++) {
                out[i].msg_hdr.msg_name = (void *)&dst[next_dst];
                out[i].msg_hdr.msg_namelen = sizeof dst[0];
                out[i].msg_hdr.msg_iov = &out_iov[i];
                out[i].msg_hdr.msg_iovlen = 1;
                next_dst = (next_dst + 1) % n_dst;
            }
            int sent = sendmmsg(fd, out, (unsigned)k, 0);
            if (sent <= 0) {
                short_sent = 1; /* a full socket buffer: the floor would be too low */
                break;
            }
            n -= sent;
        }
        floor_drain(fd);
        tick++;
        sleep_s(t0 + (double)tick * period - mono());
    }
    _exit(short_sent ? 3 : 0);
}

/* CPU seconds per session-second of the floor for n sessions' worth of `fin`'s traffic, or
 * -1 when it could not run or could not send every datagram. */
static double datagram_floor(const load_result *fin, double seconds)
{
    int n_socks = 3 * fin->n;
    int *socks = calloc((size_t)n_socks, sizeof *socks);
    struct sockaddr_in *dst = calloc((size_t)n_socks, sizeof *dst);
    int ep = epoll_create1(0), child_fd = -1, tx = -1, made = 0;
    double result = -1;
    if (!socks || !dst || ep < 0)
        goto out;
    struct sockaddr_in lo = {.sin_family = AF_INET, .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
    for (; made < n_socks; made++) {
        socklen_t len = sizeof dst[made];
        int fd = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK, 0);
        if (fd < 0 || bind(fd, (struct sockaddr *)&lo, sizeof lo) != 0 ||
            getsockname(fd, (struct sockaddr *)&dst[made], &len) != 0) {
            if (fd >= 0)
                close(fd);
            goto out;
        }
        struct epoll_event ev = {.events = EPOLLIN, .data.fd = fd};
        epoll_ctl(ep, EPOLL_CTL_ADD, fd, &ev);
        socks[made] = fd;
    }
    /* The child's socket, with the server's 4 MB buffers; and ours to send to it. */
    struct sockaddr_in child_addr;
    socklen_t len = sizeof child_addr;
    int buf = 4 << 20;
    child_fd = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK, 0);
    tx = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK, 0);
    if (child_fd < 0 || tx < 0 || bind(child_fd, (struct sockaddr *)&lo, sizeof lo) != 0 ||
        getsockname(child_fd, (struct sockaddr *)&child_addr, &len) != 0)
        goto out;
    setsockopt(child_fd, SOL_SOCKET, SO_RCVBUF, &buf, sizeof buf);
    setsockopt(child_fd, SOL_SOCKET, SO_SNDBUF, &buf, sizeof buf);
    size_t out_len = (size_t)lround(fin->sent_bytes_avg),
           in_len = (size_t)lround(fin->recv_bytes_avg);
    if (out_len < 1 || out_len > 1400 || in_len < 1 || in_len > 1400)
        goto out;
    pid_t pid = fork_on_server_cpu();
    if (pid == 0)
        floor_child(child_fd, dst, n_socks, fin->sent_pps / TICK_HZ, out_len, seconds);
    if (pid < 0)
        goto out;
    /* Read every socket epoll reports, and send the child its share each 1/60 s. */
    static uint8_t payload[1500];
    memset(payload, 0xa5, sizeof payload);
    struct epoll_event evs[EPOLL_BATCH];
    double t0 = mono(), next_send = t0, owed = 0;
    struct rusage ru;
    int status = 0;
    pid_t done = 0;
    while (done == 0 && mono() - t0 < seconds + 10) {
        int ne = epoll_wait(ep, evs, EPOLL_BATCH, 2);
        for (int e = 0; e < ne; e++)
            floor_drain(evs[e].data.fd);
        double now = mono();
        while (now >= next_send) {
            owed += fin->recv_pps / TICK_HZ;
            for (; owed >= 1; owed -= 1)
                sendto(tx, payload, in_len, MSG_DONTWAIT, (struct sockaddr *)&child_addr,
                       sizeof child_addr);
            next_send += 1.0 / TICK_HZ;
        }
        done = wait4(pid, &status, WNOHANG, &ru);
    }
    if (done == 0) {
        kill(pid, SIGKILL);
        waitpid(pid, &status, 0);
    } else if (done == pid && WIFEXITED(status) && WEXITSTATUS(status) == 0) {
        result = ru_cpu(&ru) / (seconds * (double)fin->n);
    }
out:
    for (int i = 0; i < made; i++)
        close(socks[i]);
    if (child_fd >= 0)
        close(child_fd);
    if (tx >= 0)
        close(tx);
    if (ep >= 0)
        close(ep);
    free(socks);
    free(dst);
    return result;
}

/* crane-sim on the same scenario with its script, on the server's CPU: CPU seconds per
 * simulated second (the best of 3 runs). */
static double crane_sim_cpu_per_sim_s(const char *scn_path, const char *script_path, double sim_s)
{
    char exe[512], dur[32];
    snprintf(exe, sizeof exe, "%s/crane-sim", bin_dir);
    snprintf(dur, sizeof dur, "%g", sim_s);
    double best = -1;
    for (int run = 0; run < 3; run++) {
        pid_t pid = fork_on_server_cpu();
        if (pid == 0) {
            int fd = open("/dev/null", O_WRONLY);
            dup2(fd, 1);
            execl(exe, exe, scn_path, "--script", script_path, "--duration", dur, (char *)NULL);
            _exit(127);
        }
        struct rusage ru;
        int status;
        if (pid < 0 || wait4(pid, &status, 0, &ru) < 0 || !WIFEXITED(status) ||
            WEXITSTATUS(status) != 0)
            return -1;
        double c = ru_cpu(&ru) / sim_s;
        if (best < 0 || c < best)
            best = c;
    }
    return best;
}

/* Writes a crane-sim script that moves the levers of the scenario's first crane as
 * bot_drive() does (phase 0), as a ramp to each next value every 0.1 s, for sim_s seconds:
 * a second baseline for the overhead, the simulation doing the work the load trial's
 * sessions do. Returns 0, or -1 (message printed). */
static int write_motion_script(const char *scn_path, const char *out_path, double sim_s)
{
    scenario *s = malloc(sizeof *s);
    char err[512];
    if (!s || scenario_load_file(s, scn_path, NULL, 0, NULL, err, sizeof err) != 0) {
        fprintf(stderr, "bench_net: %s\n", s ? err : "out of memory");
        free(s);
        return -1;
    }
    FILE *f = fopen(out_path, "w");
    if (!f) {
        perror(out_path);
        free(s);
        return -1;
    }
    const crane_def *cd = &s->cranes[0];
    fprintf(f, "# bench_net: the load trial's operator motion (bot_drive, phase 0)\n");
    const double step = 0.1;
    for (int k = 0; k * step < sim_s; k++) {
        double t = k * step;
        for (int a = 0; a < cd->n_axes; a++)
            fprintf(f, "%.1f ramp %s %s %.6f %.1f\n", t, cd->id, cd->axes[a].id,
                    bot_lever(cd, a, t + step, 0), step);
    }
    fprintf(f, "%.1f end\n", sim_s);
    int bad = fclose(f) != 0;
    free(s);
    return bad ? -1 : 0;
}

/* ------------------------------------------------------------------------------------------
 * 3. Input -> snapshot latency: one operator on an otherwise idle server, a busy loop.
 */
static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double pct(const double *v, int n, double p)
{
    int i = (int)ceil(p * n) - 1;
    return v[i < 0 ? 0 : i >= n ? n - 1 : i];
}

/* input_hz 0: the client's default input rate (the tick rate), whose schedule is phase-locked
 * to the server's tick; 1000: the lever change leaves within 1 ms, at a random phase. */
static int latency(const char *scn_path, int samples, double input_hz)
{
    server_proc sp;
    if (server_start(&sp, 1, scn_path, VIEWER_HZ) != 0)
        return -1;
    bot b;
    if (bot_create(&b, sp.port, server_code(&sp, 1, "operator"), 1, 0, input_hz) != 0) {
        server_stop(&sp);
        return -1;
    }
    double *from_send = calloc((size_t)samples, sizeof(double));
    double *from_set = calloc((size_t)samples, sizeof(double));
    int n = 0, axis = -1, dir = 1;
    enum { WAIT_REST, ARMED, SENT } st = WAIT_REST;
    double rest_since = -1, t_fire = 0, t_set = 0, t_sent = 0;
    uint64_t inputs_before = 0;
    uint32_t tick_at_set = 0;
    unsigned rng = 12345;
    double deadline = mono() + 30 + samples * 1.5;
    crane_input in;
    memset(&in, 0, sizeof in);
    while (n < samples && mono() < deadline) {
        double before = mono();
        cl_client_service(b.cl, 0);
        double now = mono();
        drain_events(b.cl);
        if (cl_client_state(b.cl) != CL_STATE_JOINED) {
            if (cl_client_state(b.cl) != CL_STATE_CONNECTING)
                break;
            continue;
        }
        const scenario *s = cl_client_scenario(b.cl);
        int c = cl_client_welcome(b.cl)->crane;
        if (axis < 0) {
            for (int a = 0; a < s->cranes[c].n_axes; a++)
                if (s->cranes[c].axes[a].kind == AXIS_REVOLUTE) {
                    axis = a;
                    break;
                }
            if (axis < 0)
                axis = 0;
            cl_client_set_input(b.cl, &in);
        }
        const proto_state *ps = cl_client_latest(b.cl);
        if (!ps)
            continue;
        int32_t qd = ps->crane[c].qd[axis];
        switch (st) {
        case WAIT_REST:
            if (qd != 0) {
                rest_since = -1;
            } else if (rest_since < 0) {
                rest_since = now;
            } else if (now - rest_since > 0.1) {
                rng = rng * 1664525u + 1013904223u;
                t_fire = now + 0.02 + 0.1 * (double)(rng >> 8) / (double)(1u << 24);
                st = ARMED;
            }
            break;
        case ARMED:
            if (now >= t_fire) {
                in.lever[axis] = dir;
                cl_client_set_input(b.cl, &in);
                t_set = mono();
                t_sent = 0;
                tick_at_set = ps->tick;
                inputs_before = cl_client_stats(b.cl)->inputs_sent;
                st = SENT;
            }
            break;
        case SENT:
            /* The input left in the service call that counted it: its start time is an
             * upper bound on the send time, so the latency below is never understated. */
            if (t_sent == 0 && cl_client_stats(b.cl)->inputs_sent > inputs_before)
                t_sent = before;
            if (t_sent > 0 && ps->tick != tick_at_set && (int64_t)qd * dir > 0) {
                from_send[n] = 1e3 * (now - t_sent);
                from_set[n] = 1e3 * (now - t_set);
                n++;
                in.lever[axis] = 0;
                cl_client_set_input(b.cl, &in);
                dir = -dir;
                rest_since = -1;
                st = WAIT_REST;
            }
            break;
        }
    }
    cl_client_destroy(b.cl);
    server_stop(&sp);
    if (n == 0) {
        fprintf(stderr, "bench_net: latency: no sample\n");
        free(from_send);
        free(from_set);
        return -1;
    }
    qsort(from_send, (size_t)n, sizeof(double), cmp_double);
    qsort(from_set, (size_t)n, sizeof(double), cmp_double);
    double tick_ms = 1000.0 / TICK_HZ, target = tick_ms + 2;
    if (input_hz > 0)
        printf("3. operator input -> first snapshot reflecting it (loopback, idle server, %d "
               "samples, slew lever 0 -> +-1 at random moments, client input rate %g Hz so the "
               "input leaves at a random phase of the server tick):\n",
               n, input_hz);
    else
        printf("3b. the same with the client's default input rate (%d Hz, the tick rate; its "
               "schedule keeps one phase against the server tick for the whole run), %d "
               "samples:\n",
               TICK_HZ, n);
    printf("   from the input datagram leaving the client: p50 %.2f ms, p99 %.2f ms, max %.2f ms "
           "(target p99 <= 1 tick + 2 ms = %.1f ms; baseline 1 tick = %.2f ms; p99/target "
           "%.2f) %s\n",
           pct(from_send, n, 0.5), pct(from_send, n, 0.99), from_send[n - 1], target, tick_ms,
           pct(from_send, n, 0.99) / target, pct(from_send, n, 0.99) <= target ? "MET" : "NOT MET");
    printf("   from the lever change in the client: p50 %.2f ms, p99 %.2f ms, max %.2f ms\n",
           pct(from_set, n, 0.5), pct(from_set, n, 0.99), from_set[n - 1]);
    fflush(stdout);
    free(from_send);
    free(from_set);
    return 0;
}

/* ------------------------------------------------------------------------------------------
 * 4. Wire bytes: a counting UDP relay between the bots and the server. Each client source
 * gets its own upstream socket, so every datagram is attributed to one client.
 */
#define RELAY_MAX 4

typedef struct {
    int down_fd; /* facing the clients */
    struct sockaddr_in server;
    int n;
    struct {
        struct sockaddr_in client;
        int up_fd;
        uint64_t up_pkts, up_bytes, down_pkts, down_bytes;
    } c[RELAY_MAX];
} relay;

static int udp_socket(int port)
{
    int fd = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK, 0);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port)};
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (fd < 0 || bind(fd, (struct sockaddr *)&a, sizeof a) != 0)
        return -1;
    return fd;
}

static int relay_open(relay *r, int server_port)
{
    memset(r, 0, sizeof *r);
    r->down_fd = udp_socket(0);
    r->server.sin_family = AF_INET;
    r->server.sin_port = htons((uint16_t)server_port);
    r->server.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    struct sockaddr_in a;
    socklen_t al = sizeof a;
    if (r->down_fd < 0 || getsockname(r->down_fd, (struct sockaddr *)&a, &al) != 0)
        return -1;
    return ntohs(a.sin_port);
}

static void relay_pump(relay *r)
{
    uint8_t buf[65536];
    for (;;) {
        struct sockaddr_in from;
        socklen_t fl = sizeof from;
        ssize_t len = recvfrom(r->down_fd, buf, sizeof buf, 0, (struct sockaddr *)&from, &fl);
        if (len < 0)
            break;
        int k = 0;
        while (k < r->n && (r->c[k].client.sin_port != from.sin_port ||
                            r->c[k].client.sin_addr.s_addr != from.sin_addr.s_addr))
            k++;
        if (k == r->n) {
            if (r->n == RELAY_MAX)
                continue;
            r->c[k].client = from;
            r->c[k].up_fd = udp_socket(0);
            r->n++;
        }
        r->c[k].up_pkts++;
        r->c[k].up_bytes += (uint64_t)len;
        sendto(r->c[k].up_fd, buf, (size_t)len, 0, (struct sockaddr *)&r->server, sizeof r->server);
    }
    for (int k = 0; k < r->n; k++) {
        for (;;) {
            ssize_t len = recv(r->c[k].up_fd, buf, sizeof buf, 0);
            if (len < 0)
                break;
            r->c[k].down_pkts++;
            r->c[k].down_bytes += (uint64_t)len;
            sendto(r->down_fd, buf, (size_t)len, 0, (struct sockaddr *)&r->c[k].client,
                   sizeof r->c[k].client);
        }
    }
}

static void relay_close(relay *r)
{
    for (int k = 0; k < r->n; k++)
        close(r->c[k].up_fd);
    close(r->down_fd);
}

/* Runs the three bots through the relay for `seconds`, moving or not; fills per-bot
 * wire bytes per second (with IP/UDP headers) down and up. */
/* `origin`: the time the motion counts from, the same in every run, so that every run
 * measures the same motion (the sinusoids' phase decides how much the load swings). */
static void bw_phase(relay *r, bot *bots, int moving, double origin, double seconds, double down[3],
                     double up[3])
{
    uint64_t d0[RELAY_MAX], u0[RELAY_MAX], dp0[RELAY_MAX], up0[RELAY_MAX];
    for (int k = 0; k < r->n; k++) {
        d0[k] = r->c[k].down_bytes;
        u0[k] = r->c[k].up_bytes;
        dp0[k] = r->c[k].down_pkts;
        up0[k] = r->c[k].up_pkts;
    }
    double t0 = mono(), end = t0 + seconds;
    crane_input zero;
    memset(&zero, 0, sizeof zero);
    while (mono() < end) {
        double now = mono();
        for (int i = 0; i < 3; i++) {
            if (bots[i].op) {
                if (moving)
                    bot_drive(&bots[i], now - origin);
                else
                    cl_client_set_input(bots[i].cl, &zero);
            }
            cl_client_service(bots[i].cl, 0);
            drain_events(bots[i].cl);
        }
        relay_pump(r);
        sleep_s(0.0005);
    }
    double wall = mono() - t0;
    /* Bot i is the relay's client i (bandwidth() joins them one after the other). */
    for (int i = 0; i < 3; i++) {
        int k = i;
        down[i] = ((double)(r->c[k].down_bytes - d0[k]) +
                   IPV4_UDP_HEADER * (double)(r->c[k].down_pkts - dp0[k])) /
                  wall;
        up[i] = ((double)(r->c[k].up_bytes - u0[k]) +
                 IPV4_UDP_HEADER * (double)(r->c[k].up_pkts - up0[k])) /
                wall;
    }
}

static int bandwidth(const char *scn_path, double seconds)
{
    server_proc sp;
    if (server_start(&sp, 1, scn_path, VIEWER_HZ) != 0)
        return -1;
    relay r;
    int port = relay_open(&r, sp.port);
    if (port < 0) {
        server_stop(&sp);
        return -1;
    }
    bot bots[3];
    const char *names[3] = {"operator (60 Hz snapshots)", "viewer 1 (signal, 30 Hz)",
                            "viewer 2 (signal, 30 Hz)"};
    /* One after the other, so that relay client i is bot i. */
    int made = 0;
    double until = mono() + 10;
    while (made < 3 && mono() < until) {
        if (r.n == made) {
            if (bot_create(&bots[made], port,
                           server_code(&sp, 1, made == 0 ? "operator" : "signal"), made == 0, 0.5,
                           0) != 0)
                break;
            made++;
        }
        for (int i = 0; i < made; i++)
            cl_client_service(bots[i].cl, 0);
        relay_pump(&r);
        sleep_s(0.0005);
    }
    if (made < 3 || r.n != 3) {
        fprintf(stderr, "bench_net: bandwidth: the bots did not come up\n");
        for (int i = 0; i < made; i++)
            cl_client_destroy(bots[i].cl);
        relay_close(&r);
        server_stop(&sp);
        return -1;
    }
    /* Join and let the scene settle (the crane starts at rest) for 3 s. */
    until = mono() + 3;
    while (mono() < until) {
        for (int i = 0; i < 3; i++) {
            cl_client_service(bots[i].cl, 0);
            drain_events(bots[i].cl);
        }
        relay_pump(&r);
        sleep_s(0.0005);
    }
    double idle_d[3], idle_u[3], mov_d[3], mov_u[3];
    bw_phase(&r, bots, 0, 0, seconds, idle_d, idle_u);
    double origin = mono();
    bw_phase(&r, bots, 1, origin, 2, mov_d, mov_u); /* get moving */
    bw_phase(&r, bots, 1, origin, seconds, mov_d, mov_u);
    int all_joined = 1;
    for (int i = 0; i < 3; i++)
        all_joined &= cl_client_state(bots[i].cl) == CL_STATE_JOINED;
    printf("4. wire bytes per client, per second, with 28 B IPv4+UDP per datagram (ENet headers "
           "inside), counted by a relay; %g s per phase%s:\n",
           seconds, all_joined ? "" : " (A BOT DROPPED OUT: figures invalid)");
    printf("   %-28s %12s %12s %12s   %12s %12s %12s\n", "client", "idle down", "idle up",
           "idle total", "moving down", "moving up", "moving total");
    for (int i = 0; i < 3; i++)
        printf("   %-28s %8.0f B/s %8.0f B/s %8.0f B/s   %8.0f B/s %8.0f B/s %8.0f B/s\n", names[i],
               idle_d[i], idle_u[i], idle_d[i] + idle_u[i], mov_d[i], mov_u[i],
               mov_d[i] + mov_u[i]);
    double vi = fmax(idle_d[1] + idle_u[1], idle_d[2] + idle_u[2]);
    double vm = fmax(mov_d[1] + mov_u[1], mov_d[2] + mov_u[2]);
    printf("   viewer at 30 Hz (worse of the two): idle %.2f KB/s (target <= 1.5 KB/s, ratio "
           "%.2f) %s; moving %.2f KB/s (target <= 3 KB/s, ratio %.2f) %s  [1 KB = 1000 B]\n",
           vi / 1000, vi / 1500, vi <= 1500 ? "MET" : "NOT MET", vm / 1000, vm / 3000,
           vm <= 3000 ? "MET" : "NOT MET");
    printf("   operator at 60 Hz: idle %.2f KB/s, moving %.2f KB/s (same targets: %s, %s)\n",
           (idle_d[0] + idle_u[0]) / 1000, (mov_d[0] + mov_u[0]) / 1000,
           idle_d[0] + idle_u[0] <= 1500 ? "met" : "not met",
           mov_d[0] + mov_u[0] <= 3000 ? "met" : "not met");
    fflush(stdout);
    for (int i = 0; i < 3; i++)
        cl_client_destroy(bots[i].cl);
    relay_close(&r);
    server_stop(&sp);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 3) {
        fprintf(stderr, "usage: bench_net BIN_DIR SCENARIO_DIR\n");
        return 2;
    }
    bin_dir = argv[1];
    scn_dir = argv[2];
    signal(SIGPIPE, SIG_IGN);
    pin(0, BENCH_CPU);
    char scenario_file[512], script_file[512];
    snprintf(scenario_file, sizeof scenario_file, "%s/s0-tower-lift.json", scn_dir);
    snprintf(script_file, sizeof script_file, "%s/s0-tower-lift.script", scn_dir);
    /* 1,500 bots are 1,500 UDP sockets. */
    struct rlimit rl;
    if (getrlimit(RLIMIT_NOFILE, &rl) == 0) {
        rl.rlim_cur = rl.rlim_max;
        setrlimit(RLIMIT_NOFILE, &rl);
    }
    int failures = 0;
    char rt_what[160];
    choose_rt(rt_what, sizeof rt_what);
    printf("bench_net: crane-server on CPU %d at %s, this load generator on CPU %d, "
           "loopback; scenario s0-tower-lift, tick %d Hz, viewers %d Hz\n",
           SERVER_CPU, rt_what, BENCH_CPU, TICK_HZ, VIEWER_HZ);
    fflush(stdout);

    if (only("load")) {
        double final_s = env_num("BENCH_NET_SECONDS", 300);
        double search_s = env_num("BENCH_NET_SEARCH_SECONDS", 20);
        const char *steps_env = getenv("BENCH_NET_STEPS");
        char steps[256];
        snprintf(steps, sizeof steps, "%s",
                 steps_env && *steps_env ? steps_env
                                         : "50,100,150,200,250,300,350,400,500,600,800,1000");
        printf("1. sessions per core: search, %g s per trial (3 bots per session: operator "
               "moving, 2 signal persons):\n",
               search_s);
        fflush(stdout);
        load_result best = {0}, prev = {0}, r;
        int limited = 0;
        for (char *tok = strtok(steps, ","); tok; tok = strtok(NULL, ",")) {
            int n = atoi(tok);
            if (n < 1 || n > 1024)
                continue;
            if (load_trial(n, search_s, scenario_file, &r) != 0) {
                printf("  N=%d: trial did not run\n", n);
                failures++;
                break;
            }
            print_trial(&r);
            if (!r.ok) {
                /* A failure is confirmed once: on a shared VM one stall of the host fails a
                 * trial at any N (seen: one late tick at N = 50, the server at 10 %). */
                printf("  N=%d again, to confirm the failure%s:\n", n,
                       r.disturbed ? " (other processes took the CPUs)" : "");
                fflush(stdout);
                if (load_trial(n, search_s, scenario_file, &r) == 0)
                    print_trial(&r);
            }
            if (!r.ok) {
                limited = r.generator_limited;
                break;
            }
            prev = best;
            best = r;
        }
        if (best.n == 0) {
            printf("1. sessions per core: no N passed\n");
        } else {
            load_result fin;
            printf("1. final run at N=%d for %g s:\n", best.n, final_s);
            fflush(stdout);
            int rc = load_trial(best.n, final_s, scenario_file, &fin);
            if (rc == 0)
                print_trial(&fin);
            if (rc == 0 && !fin.ok && fin.disturbed) {
                printf("1. final run disturbed by other processes; once more at N=%d:\n", best.n);
                fflush(stdout);
                rc = load_trial(best.n, final_s, scenario_file, &fin);
                if (rc == 0)
                    print_trial(&fin);
            }
            if (rc == 0 && !fin.ok && prev.n > 0) {
                /* One step back, once, so the figure is a count that held for the period. */
                printf("1. final run at N=%d failed; again at N=%d for %g s:\n", best.n, prev.n,
                       final_s);
                fflush(stdout);
                rc = load_trial(prev.n, final_s, scenario_file, &fin);
                if (rc == 0)
                    print_trial(&fin);
            }
            if (rc != 0) {
                printf("  final run did not run\n");
                failures++;
            } else {
                final_n = fin.ok ? fin.n : 0;
                printf("1. sessions per core (60 Hz, 3 clients each, zero late ticks over %.0f "
                       "s): %d%s%s (target >= 500, ratio %.2f) %s\n",
                       fin.seconds, fin.ok ? fin.n : 0,
                       fin.disturbed ? " [other processes were using the CPUs]" : "",
                       limited ? " -- the next step was limited by the load generator, not "
                                 "the server"
                               : "",
                       (fin.ok ? fin.n : 0) / 500.0, fin.ok && fin.n >= 500 ? "MET" : "NOT MET");
                printf("   server CPU at N=%d: %.1f %% of one core (%.2f ms per session-second; "
                       "N / CPU fraction = %.0f sessions if CPU were the only limit)\n",
                       fin.n, 100 * fin.server_cpu, 1e3 * fin.server_cpu / fin.n,
                       fin.n / fin.server_cpu);
                printf("   at load, per client (server's ENet totals + 28 B/datagram): down "
                       "%.0f B/s, up %.0f B/s\n",
                       fin.down_Bps_client, fin.up_Bps_client);
                /* Baseline in the same run: ENet's one system call per datagram. */
                load_result base;
                udp_batch_off = 1;
                int brc = load_trial(fin.n, search_s, scenario_file, &base);
                udp_batch_off = 0;
                if (brc == 0) {
                    printf("   baseline, crane-server --udp-batch off (one system call per "
                           "datagram, ENet's own), N=%d for %.0f s:\n",
                           fin.n, base.seconds);
                    print_trial(&base);
                    printf("   server CPU batched / unbatched: %.1f %% / %.1f %% of a core = "
                           "%.2f\n",
                           100 * fin.server_cpu, 100 * base.server_cpu,
                           base.server_cpu > 0 ? fin.server_cpu / base.server_cpu : 0);
                }
                double sim = crane_sim_cpu_per_sim_s(scenario_file, script_file, 105);
                if (sim <= 0) {
                    printf("2. server overhead: crane-sim did not run\n");
                    failures++;
                } else {
                    double per_session = fin.server_cpu / fin.n;
                    printf("2. server overhead: server CPU per session-second %.3f ms / "
                           "crane-sim CPU per simulated second %.3f ms (s0 + script, 105 s, "
                           "best of 3) = %.2f (target <= 1.5) %s\n",
                           1e3 * per_session, 1e3 * sim, per_session / sim,
                           per_session / sim <= 1.5 ? "MET" : "NOT MET");
                    char motion[512];
                    snprintf(motion, sizeof motion, "/tmp/bench_net_%d_motion.script",
                             (int)getpid());
                    double sim2 = write_motion_script(scenario_file, motion, 105) == 0
                                      ? crane_sim_cpu_per_sim_s(scenario_file, motion, 105)
                                      : -1;
                    if (sim2 > 0)
                        printf("   against crane-sim driven like the load trial's operators "
                               "(their sinusoids as a script, 105 s, best of 3): %.3f ms per "
                               "simulated second, ratio %.2f\n",
                               1e3 * sim2, per_session / sim2);
                    unlink(motion);
                    double fl = datagram_floor(&fin, 20);
                    if (fl > 0)
                        printf("   datagram floor: the final run's datagrams alone (%.0f/s "
                               "out of %.0f B, %.0f/s in of %.0f B; sendmmsg/recvmmsg, no "
                               "ENet, no simulation) cost a bare process on CPU 0 %.3f ms "
                               "per session-second (%.0f %% of the server's); with crane-sim's "
                               "%.3f ms, a server sending one datagram per snapshot could at "
                               "best reach a ratio of %.2f here\n",
                               fin.sent_pps, fin.sent_bytes_avg, fin.recv_pps, fin.recv_bytes_avg,
                               1e3 * fl, 100 * fl / per_session, 1e3 * sim, (fl + sim) / sim);
                    else
                        printf("   datagram floor: did not run, or could not send all its "
                               "datagrams\n");
                }
            }
        }
        fflush(stdout);
    }
    if (only("record")) {
        /* The recorder's cost: the load split over two servers that run at the same time on
         * the same CPU, one recording and one not, roles swapped from pair to pair (so the
         * order in which the bots are serviced cancels); each pair gives one ratio, on / off.
         * The two servers see the same drift of this VM's speed, which between trials run one
         * after another was larger than the effect measured (40-58 % of a core at the same
         * load). The figure is the median of the pairs' ratios, printed with their range. */
        int n = (int)env_num("BENCH_NET_RECORD_N", final_n > 0 ? final_n : 500);
        double secs = env_num("BENCH_NET_RECORD_SECONDS", 20);
        int pairs = (int)env_num("BENCH_NET_RECORD_PAIRS", 4);
        if (pairs < 1)
            pairs = 1;
        if (pairs > 32)
            pairs = 32;
        n -= n % 2;
        char dir[] = "/tmp/bench_net_rec_XXXXXX";
        if (n < 2 || !mkdtemp(dir)) {
            printf("5. recorder cost: no temporary folder (or N < 2)\n");
            failures++;
        } else {
            double cpu_on = 0, cpu_off = 0, ratios[32];
            int ok = 1, late = 0, done = 0;
            for (int pr = 0; pr < pairs && ok; pr++) {
                int rec_k = pr % 2; /* the server that records in this pair */
                char on_dir[300];
                snprintf(on_dir, sizeof on_dir, "%s/data%d", dir, pr);
                const char *dirs[2] = {rec_k == 0 ? on_dir : "", rec_k == 1 ? on_dir : ""};
                load_result r;
                double cpu[2] = {0, 0};
                ok = load_trial_on(2, n, secs, scenario_file, dirs, &r, cpu) == 0;
                if (ok) {
                    printf("   pair %d, server %d recording, %d sessions each: server CPU "
                           "recording %.1f %%, not %.1f %% of a core; both:",
                           pr + 1, rec_k + 1, n / 2, 100 * cpu[rec_k], 100 * cpu[1 - rec_k]);
                    print_trial(&r);
                    late += !r.ok;
                    if (cpu[1 - rec_k] > 0) {
                        ratios[done++] = cpu[rec_k] / cpu[1 - rec_k];
                        cpu_on += cpu[rec_k];
                        cpu_off += cpu[1 - rec_k];
                    }
                }
            }
            char cmd[300];
            snprintf(cmd, sizeof cmd, "du -sb %s | cut -f1", dir);
            FILE *du = popen(cmd, "r");
            double bytes = 0;
            if (du) {
                if (fscanf(du, "%lf", &bytes) != 1)
                    bytes = 0;
                pclose(du);
            }
            snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
            if (system(cmd) != 0)
                fprintf(stderr, "bench_net: could not remove %s\n", dir);
            if (!ok || done == 0) {
                printf("5. recorder cost: a trial did not run\n");
                failures++;
            } else {
                qsort(ratios, (size_t)done, sizeof ratios[0], cmp_double);
                double median = done % 2 ? ratios[done / 2]
                                         : 0.5 * (ratios[done / 2 - 1] + ratios[done / 2]);
                int half = n / 2;
                printf("5. recorder cost at N=%d (%d pairs of two servers of %d sessions at once, "
                       "%.0f s): server CPU recording on / off, median of the pairs %.3f (range "
                       "%.3f-%.3f; pooled %.3f ms / %.3f ms per session-second = %.3f) (target "
                       "<= 1.05) %s%s; %.0f B recorded per session-hour of this load\n",
                       n, done, half, secs, median, ratios[0], ratios[done - 1],
                       1e3 * cpu_on / done / half, 1e3 * cpu_off / done / half, cpu_on / cpu_off,
                       median <= 1.05 ? "MET" : "NOT MET",
                       late ? " [a trial had late ticks]" : "",
                       bytes / (done * half * secs) * 3600);
            }
        }
        fflush(stdout);
    }
    if (only("latency")) {
        int samples = (int)env_num("BENCH_NET_SAMPLES", 300);
        if (latency(scenario_file, samples, 1000) != 0)
            failures++;
        if (latency(scenario_file, samples / 2, 0) != 0)
            failures++;
    }
    if (only("bandwidth") && bandwidth(scenario_file, env_num("BENCH_NET_BW_SECONDS", 20)) != 0)
        failures++;
    return failures ? 1 : 0;
}
