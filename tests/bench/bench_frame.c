/*
 * bench_frame: the windowed client's figures of `make bench` (docs/benchmarks.md, "Windowed
 * client"), measured on this machine's display (scripts/bench.sh starts Xvfb when there is
 * none; Mesa's llvmpipe when LIBGL_ALWAYS_SOFTWARE=1):
 *   1. baseline, in this process: frames that only clear the 1280 x 720 window and swap
 *      (the floor any frame pays here), without and with 4x multisampling; then the renderer
 *      alone: every camera on the scenario's initial state with a full HUD, paced like the
 *      client, with no server and no other client (what part 2 adds is their contention);
 *   2. frame time: a real crane-server on loopback with the largest scenario (LR 1600,
 *      BENCH_FRAME_SCENARIO), a headless operator slewing and hoisting from a script, and
 *      the windowed crane-client at 1280 x 720 as an observer, once per camera for
 *      BENCH_FRAME_SECONDS each; the client's own stats line gives frame time p50/p95 (a
 *      frame is everything from polling input to the end of the swap) and its CPU per frame;
 *   3. connect -> first rendered frame: from the fork of crane-client to the end of the swap
 *      of its first frame of the session (the client prints that CLOCK_MONOTONIC time), over
 *      every start of part 2 and BENCH_FRAME_STARTS more, with the client's own breakdown;
 *   4. the old default for comparison: one camera again with --msaa 4.
 * Each figure is printed with its target and the ratio figure / target. It prints; it fails
 * (exit 1) only when something does not run (no display, no server, a client that fails).
 *
 * usage: bench_frame BIN_DIR SCENARIO_DIR
 * environment: BENCH_FRAME_SECONDS (per camera, 8), BENCH_FRAME_STARTS (extra starts, 5),
 * BENCH_FRAME_SCENARIO (file in SCENARIO_DIR, s4-lr1600-capacity.json), BENCH_FRAME_CAMERAS
 * (a comma-separated list: only those cameras, e.g. to profile one).
 */
#define _POSIX_C_SOURCE 200809L
#include "gfx_local.h"
#include "../support/child.h"

#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#define TARGET_P95_MS 8.0
#define TARGET_FIRST_FRAME_MS 500.0
#define WIDTH 1280
#define HEIGHT 720
#define MAX_RUNS 32

static const char *bin_dir, *scn_dir;

static double mono(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double env_num(const char *name, double def)
{
    const char *v = getenv(name);
    return v && *v ? atof(v) : def;
}

static int cmp_double(const void *x, const void *y)
{
    double a = *(const double *)x, b = *(const double *)y;
    return (a > b) - (a < b);
}

/* The q-quantile (0..1) of n values (sorts them). */
static double quantile(double *v, int n, double q)
{
    if (n <= 0)
        return NAN;
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    int i = (int)(q * n);
    return v[i < n ? i : n - 1];
}

/* The share of both CPUs that other processes took over the last `s` seconds, from
 * /proc/stat, minus what this process tree used (children we waited for included): the
 * machine is shared, and the figures below mean little when it is busy. */
typedef struct {
    unsigned long long busy, total;
} cpu_sample;

/* CPU seconds of this process and of the children it has waited for. */
static double our_cpu(void)
{
    struct rusage a, b;
    getrusage(RUSAGE_SELF, &a);
    getrusage(RUSAGE_CHILDREN, &b);
    return (double)(a.ru_utime.tv_sec + a.ru_stime.tv_sec + b.ru_utime.tv_sec + b.ru_stime.tv_sec) +
           1e-6 * (double)(a.ru_utime.tv_usec + a.ru_stime.tv_usec + b.ru_utime.tv_usec +
                           b.ru_stime.tv_usec);
}

static cpu_sample cpu_read(void)
{
    cpu_sample c = {0, 0};
    FILE *f = fopen("/proc/stat", "r");
    if (!f)
        return c;
    unsigned long long v[8] = {0};
    if (fscanf(f, "cpu %llu %llu %llu %llu %llu %llu %llu %llu", &v[0], &v[1], &v[2], &v[3], &v[4],
               &v[5], &v[6], &v[7]) == 8) {
        c.busy = v[0] + v[1] + v[2] + v[5] + v[6] + v[7];
        c.total = c.busy + v[3] + v[4];
    }
    fclose(f);
    return c;
}

/* ---- part 1: the baseline, in this process ---------------------------------------------- */

/* A 1280 x 720 window without vsync, or NULL (said on stderr). */
static win_window *bench_window(void)
{
    char err[512];
    win_window *w = win_create(
        &(win_config){.width = WIDTH, .height = HEIGHT, .vsync = 0, .title = "bench_frame"}, err,
        sizeof err);
    if (!w)
        fprintf(stderr, "bench_frame: %s\n", err);
    return w;
}

static int baseline(int samples, double seconds, double *p50, double *p95)
{
    char err[512];
    win_window *w = bench_window();
    if (!w)
        return -1;
    gfx_renderer *r = gfx_renderer_create(samples, err, sizeof err);
    gfx_scene *sc = calloc(1, sizeof *sc);
    static double ms[20000];
    int n = 0;
    if (!r || !sc) {
        fprintf(stderr, "bench_frame: renderer: %s\n", r ? "out of memory" : err);
        gfx_renderer_destroy(r);
        free(sc);
        win_destroy(w);
        return -1;
    }
    gfx_camera cam = {.eye = v3(0, -50, 20),
                      .fwd = v3(0, 1, -0.3),
                      .up = v3(0, 0, 1),
                      .fovy_rad = 0.87,
                      .znear = 0.2,
                      .zfar = 3000};
    win_input in;
    memset(&in, 0, sizeof in);
    double end = mono() + seconds;
    while (mono() < end && n < (int)(sizeof ms / sizeof ms[0])) {
        double t0 = mono();
        win_poll(w, &in);
        int ww, wh, fw, fh;
        win_size(w, &ww, &wh, &fw, &fh);
        /* an empty scene without ground and without HUD: clear (and resolve) only */
        gfx_renderer_draw(r, sc, &cam, fw, fh, NULL, ww, wh);
        win_swap(w);
        ms[n++] = (mono() - t0) * 1000.0;
    }
    /* the first frames pay for shader compilation and buffer set-up: not a steady frame */
    int skip = n > 20 ? 10 : 0;
    *p50 = quantile(ms + skip, n - skip, 0.50);
    *p95 = quantile(ms + skip, n - skip, 0.95);
    gfx_renderer_destroy(r);
    free(sc);
    win_destroy(w);
    return 0;
}

/* CPU seconds of this process (every thread). */
static double self_cpu(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ---- part 1b: the renderer alone, in this process ---------------------------------------- */

/* Every camera of the scenario on its initial state with a full HUD (LMI, a message, the
 * connection lines), rendered `frames` times, paced like the client (a frame starts every
 * 1/120 s at most), with nothing else running in this process: the
 * renderer's own cost, without the network, the interpolation or the other processes of
 * part 2 (their contention is most of the spread there). */
static int renderer_alone(const scenario *scn, int frames)
{
    char err[512];
    win_window *w = bench_window();
    if (!w)
        return -1;
    gfx_renderer *r = gfx_renderer_create(0, err, sizeof err);
    gfx_scene *sc = calloc(1, sizeof *sc);
    hud_batch *hb = calloc(1, sizeof *hb);
    hud_font *font = calloc(1, sizeof *font);
    world *wd = world_create(scn);
    proto_state *ps = calloc(1, sizeof *ps);
    proto_view *pv = calloc(1, sizeof *pv);
    double *ms = calloc((size_t)frames, sizeof *ms);
    int rc = -1;
    if (!r || !sc || !hb || !font || !wd || !ps || !pv || !ms) {
        fprintf(stderr, "bench_frame: renderer alone: %s\n", r ? "out of memory" : err);
        goto done;
    }
    if (hud_font_load(font, NULL, err, sizeof err) != 0) {
        fprintf(stderr, "bench_frame: font: %s\n", err);
        goto done;
    }
    gfx_renderer_set_font(r, font);
    hb->font = font;
    proto_state_from_world(ps, scn, world_get_state(wd), NULL);
    proto_state_to_view(ps, scn, pv);
    gfx_scene_build(sc, scn);
    gfx_scene_update(sc, scn, pv, 0.0);
    static gfx_camlist cams;
    gfx_camlist_init(&cams, scn);
    static hud_info hi;
    memset(&hi, 0, sizeof hi);
    hi.w = WIDTH;
    hi.h = HEIGHT;
    hi.role = ROLE_OBSERVER;
    hi.scn = scn;
    hi.view = pv;
    hi.radius_m = cl_view_radius(scn, pv, 0, 0.0);
    hi.capacity_pct = pv->capacity_pct[0];
    hi.capacity_kg = scn->n_cranes > 0 ? sim_chart_capacity(&scn->cranes[0], hi.radius_m) : 0;
    hi.load_kg = hi.capacity_pct / 100.0 * hi.capacity_kg;
    hi.hook_z = cl_view_hook(scn, pv, 0, 0.0).z - scn->ground_z;
    hi.has_boom = 1;
    hi.boom_deg = 60.0;
    hi.has_chart = hi.has_radius = hi.has_slew = 1; /* the whole LMI panel */
    hi.lmi_state = HUD_LMI_NORMAL;
    hi.n_msgs = 1;
    hi.msg_count[0] = 1;
    snprintf(hi.msg[0], sizeof hi.msg[0], "bench joined as observer");
    hi.msg_rgb[0][0] = hi.msg_rgb[0][1] = hi.msg_rgb[0][2] = 1.0f;
    hi.n_roster = 1;
    snprintf(hi.roster[0], sizeof hi.roster[0], "bench (observer)");
    hi.rtt_ms = 5;
    hi.snap_rate = 20;
    hi.delay_ms = 100;
    hi.fps = 150;
    gfx_renderer_warm_up(r, WIDTH, HEIGHT);
    win_input in;
    memset(&in, 0, sizeof in);
    printf("  renderer alone (this process, the scenario's initial state, full HUD, %d frames "
           "per camera):\n",
           frames);
    for (int c = 0; c < cams.n; c++) {
        gfx_camera cam = gfx_cam_compute(&cams.cam[c], scn, pv, 0.0);
        hi.camera = cams.cam[c].name;
        int n = 0;
        double cpu0 = 0;
        for (int f = 0; f < frames + 10; f++) {
            if (f == 10)
                cpu0 = self_cpu();
            double t0 = mono();
            win_poll(w, &in);
            int ww, wh, fw, fh;
            win_size(w, &ww, &wh, &fw, &fh);
            hi.now = t0;
            hud_batch_clear(hb);
            hud_draw(hb, &hi);
            gfx_renderer_draw(r, sc, &cam, fw, fh, hb, ww, wh);
            win_swap(w);
            double t1 = mono();
            if (f >= 10) /* the first frames of a camera settle llvmpipe's bins */
                ms[n++] = (t1 - t0) * 1000.0;
            /* paced as the client paces itself: the rest of a 1/120 s frame is idle */
            double rest = 1.0 / 120.0 - (t1 - t0);
            if (rest > 0) {
                struct timespec ts = {0, (long)(rest * 1e9)};
                nanosleep(&ts, NULL);
            }
        }
        double cpu_ms = n > 0 ? (self_cpu() - cpu0) * 1000.0 / n : 0;
        double p50 = quantile(ms, n, 0.50), p95 = quantile(ms, n, 0.95);
        printf(
            "    camera %-10s p50 %6.2f ms  p95 %6.2f ms  CPU per frame %5.2f ms (every thread)\n",
            cams.cam[c].name, p50, p95, cpu_ms);
    }
    fflush(stdout);
    rc = 0;
done:
    if (font->atlas)
        hud_font_free(font);
    free(font);
    free(ms);
    free(pv);
    free(ps);
    world_destroy(wd);
    free(hb);
    free(sc);
    gfx_renderer_destroy(r);
    win_destroy(w);
    return rc;
}

/* ---- processes --------------------------------------------------------------------------- */

typedef struct {
    pid_t pid;
    int port;
    char op_code[32], obs_code[32];
} server_proc;

static int server_start(server_proc *sp, const char *scn_path, const char *log)
{
    memset(sp, 0, sizeof *sp);
    char exe[512];
    snprintf(exe, sizeof exe, "%s/crane-server", bin_dir);
    char *argv[] = {exe,          "--port",         "0", "--bind", "127.0.0.1",
                    "--scenario", (char *)scn_path, NULL};
    int out[2];
    if (pipe(out) != 0)
        return -1;
    fflush(stdout);
    pid_t parent = getpid();
    pid_t pid = fork();
    if (pid == 0) {
        child_dies_with(parent);
        FILE *lf = freopen(log, "w", stderr);
        (void)lf;
        dup2(out[1], 1);
        close(out[0]);
        execv(exe, argv);
        _exit(127);
    }
    close(out[1]);
    if (pid < 0)
        return -1;
    sp->pid = pid;
    FILE *f = fdopen(out[0], "r");
    char line[256];
    int ready = 0;
    while (f && fgets(line, sizeof line, f)) {
        int session;
        char role[32], crane[32], code[32];
        if (strncmp(line, "listening ", 10) == 0) {
            const char *colon = strrchr(line, ':');
            sp->port = colon ? atoi(colon + 1) : 0;
        } else if (sscanf(line, "seat %d %31s %31s %31s", &session, role, crane, code) == 4) {
            if (strcmp(role, "operator") == 0 && !sp->op_code[0])
                snprintf(sp->op_code, sizeof sp->op_code, "%s", code);
            if (strcmp(role, "observer") == 0 && !sp->obs_code[0])
                snprintf(sp->obs_code, sizeof sp->obs_code, "%s", code);
        } else if (strncmp(line, "ready", 5) == 0) {
            ready = 1;
            break;
        }
    }
    if (f)
        fclose(f);
    if (!ready || !sp->port || !sp->op_code[0] || !sp->obs_code[0]) {
        fprintf(stderr, "bench_frame: crane-server did not start (log %s)\n", log);
        kill(pid, SIGKILL);
        waitpid(pid, NULL, 0);
        return -1;
    }
    return 0;
}

static pid_t spawn(char *const argv[], const char *err_path)
{
    fflush(stdout); /* or the child's freopen would print our buffered lines again */
    pid_t parent = getpid();
    pid_t pid = fork();
    if (pid == 0) {
        child_dies_with(parent);
        FILE *f = freopen(err_path, "w", stderr);
        (void)f;
        FILE *o = freopen("/dev/null", "w", stdout);
        (void)o;
        execv(argv[0], argv);
        _exit(127);
    }
    return pid;
}

static void stop(pid_t pid)
{
    if (pid <= 0)
        return;
    kill(pid, SIGTERM);
    for (int i = 0; i < 50; i++) {
        if (waitpid(pid, NULL, WNOHANG) == pid)
            return;
        struct timespec ts = {0, 100000000};
        nanosleep(&ts, NULL);
    }
    kill(pid, SIGKILL);
    waitpid(pid, NULL, 0);
}

/* An operator script for the scenario's first crane: slew to and fro and hoist a little,
 * for `seconds` (the axis ids are the definition's, so it fits any crane with a slew). */
static int write_script(const scenario *s, const char *path, double seconds)
{
    if (s->n_cranes < 1)
        return -1;
    const crane_def *c = &s->cranes[0];
    const char *slew = NULL, *hoist = NULL;
    for (int i = 0; i < c->n_axes; i++) {
        if (!slew && c->axes[i].kind == AXIS_REVOLUTE)
            slew = c->axes[i].id;
        if (!hoist && c->axes[i].kind == AXIS_HOIST)
            hoist = c->axes[i].id;
    }
    FILE *f = fopen(path, "w");
    if (!f)
        return -1;
    if (hoist)
        fprintf(f, "0 ramp %s %s -0.5 1\n3 ramp %s %s 0 1\n", c->id, hoist, c->id, hoist);
    if (slew)
        for (double t = 0; t < seconds; t += 20)
            fprintf(f, "%.1f ramp %s %s 0.5 3\n%.1f ramp %s %s -0.5 6\n", t, c->id, slew, t + 10,
                    c->id, slew);
    fprintf(f, "%.1f end\n", seconds);
    fclose(f);
    return 0;
}

typedef struct {
    char camera[40];
    int msaa;
    int ok;
    int frames;
    double p50, p95, cpu_ms;
    double first_ms;    /* fork -> end of the first frame's swap */
    double internal_ms; /* the client's connect_to_first_frame_ms */
    double window_ms, renderer_ms, warm_ms, welcome_ms, snapshot_ms;
} run_result;

static double field(const char *text, const char *name)
{
    const char *p = strstr(text, name);
    return p ? atof(p + strlen(name)) : NAN;
}

/* One windowed client as observer for `seconds` after its join; parses its stats line. */
static int run_client(const server_proc *sp, const char *camera, int msaa, double seconds,
                      const char *err_path, run_result *res)
{
    memset(res, 0, sizeof *res);
    snprintf(res->camera, sizeof res->camera, "%s", camera ? camera : "(default)");
    res->msaa = msaa;
    char exe[512], conn[64], dur[32], ms[8];
    snprintf(exe, sizeof exe, "%s/crane-client", bin_dir);
    snprintf(conn, sizeof conn, "127.0.0.1:%d", sp->port);
    snprintf(dur, sizeof dur, "%.1f", seconds);
    snprintf(ms, sizeof ms, "%d", msaa);
    char *argv[24];
    int n = 0;
    argv[n++] = exe;
    argv[n++] = "--connect";
    argv[n++] = conn;
    argv[n++] = "--code";
    argv[n++] = (char *)sp->obs_code;
    argv[n++] = "--name";
    argv[n++] = "bench-window";
    argv[n++] = "--size";
    argv[n++] = "1280x720";
    argv[n++] = "--duration";
    argv[n++] = dur;
    if (msaa >= 0) {
        argv[n++] = "--msaa";
        argv[n++] = ms;
    }
    if (camera) {
        argv[n++] = "--camera";
        argv[n++] = (char *)camera;
    }
    argv[n] = NULL;
    double t_fork = mono();
    pid_t pid = spawn(argv, err_path);
    if (pid < 0)
        return -1;
    int st = 0;
    double deadline = mono() + seconds + 30;
    while (waitpid(pid, &st, WNOHANG) == 0) {
        if (mono() > deadline) {
            stop(pid);
            fprintf(stderr, "bench_frame: crane-client did not stop (see %s)\n", err_path);
            return -1;
        }
        struct timespec ts = {0, 20000000};
        nanosleep(&ts, NULL);
    }
    FILE *f = fopen(err_path, "r");
    char text[8192] = "";
    size_t len = f ? fread(text, 1, sizeof text - 1, f) : 0;
    text[len] = '\0';
    if (f)
        fclose(f);
    const char *line = strstr(text, "crane-client: frames=");
    if (!WIFEXITED(st) || WEXITSTATUS(st) != 0 || !line) {
        fprintf(stderr, "bench_frame: crane-client --camera %s failed (status %d); see %s\n",
                res->camera, WIFEXITED(st) ? WEXITSTATUS(st) : -1, err_path);
        return -1;
    }
    res->frames = (int)field(line, "frames=");
    res->p50 = field(line, "frame_ms_p50=");
    res->p95 = field(line, "frame_ms_p95=");
    res->cpu_ms = field(line, "frame_cpu_ms=");
    res->internal_ms = field(line, "connect_to_first_frame_ms=");
    res->window_ms = field(line, " window=");
    res->renderer_ms = field(line, " renderer=");
    res->warm_ms = field(line, " warm_up=");
    res->welcome_ms = field(line, " welcome=");
    res->snapshot_ms = field(line, " first_snapshot=");
    res->first_ms = (field(line, "first_frame_mono_s=") - t_fork) * 1000.0;
    res->ok = 1;
    return 0;
}

static const char *verdict(double v, double target)
{
    return isfinite(v) && v <= target ? "MET" : "NOT MET";
}

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: bench_frame BIN_DIR SCENARIO_DIR\n");
        return 1;
    }
    bin_dir = argv[1];
    scn_dir = argv[2];
    double seconds = env_num("BENCH_FRAME_SECONDS", 8);
    int starts = (int)env_num("BENCH_FRAME_STARTS", 5);
    const char *scn_name = getenv("BENCH_FRAME_SCENARIO");
    if (!scn_name || !*scn_name)
        scn_name = "s4-lr1600-capacity.json";
    if (starts < 0)
        starts = 0;
    if (starts > MAX_RUNS / 2)
        starts = MAX_RUNS / 2;
    char scn_path[1024], err[512];
    snprintf(scn_path, sizeof scn_path, "%s/%s", scn_dir, scn_name);
    static scenario scn;
    if (scenario_load_file(&scn, scn_path, NULL, 0, NULL, err, sizeof err) != 0) {
        fprintf(stderr, "bench_frame: %s\n", err);
        return 1;
    }
    const char *lp = getenv("LP_NUM_THREADS");
    printf("windowed client (bench_frame): %s, %d x %d, display %s, LIBGL_ALWAYS_SOFTWARE=%s, "
           "LP_NUM_THREADS=%s (llvmpipe's default is one thread per CPU: %ld)\n",
           scn_name, WIDTH, HEIGHT, getenv("DISPLAY") ? getenv("DISPLAY") : "(none)",
           getenv("LIBGL_ALWAYS_SOFTWARE") ? getenv("LIBGL_ALWAYS_SOFTWARE") : "(unset)",
           lp ? lp : "(unset)", sysconf(_SC_NPROCESSORS_ONLN));
    fflush(stdout);

    /* 1. baseline */
    double b50, b95, m50, m95;
    if (baseline(0, 3.0, &b50, &b95) != 0 || baseline(4, 3.0, &m50, &m95) != 0)
        return 1;
    printf("  baseline, clear + swap only (this process): p50 %.2f ms, p95 %.2f ms; with 4x "
           "MSAA (clear + resolve + swap): p50 %.2f ms, p95 %.2f ms\n",
           b50, b95, m50, m95);
    fflush(stdout);

    if (renderer_alone(&scn, (int)env_num("BENCH_FRAME_ALONE_FRAMES", 300)) != 0)
        return 1;

    /* 2. a server, an operator moving the crane, a window per camera */
    char log[256], script_path[256], op_err[256], win_err[256];
    snprintf(log, sizeof log, "/tmp/bench_frame_%d_server.log", (int)getpid());
    snprintf(script_path, sizeof script_path, "/tmp/bench_frame_%d.script", (int)getpid());
    snprintf(op_err, sizeof op_err, "/tmp/bench_frame_%d_operator.err", (int)getpid());
    snprintf(win_err, sizeof win_err, "/tmp/bench_frame_%d_window.err", (int)getpid());
    server_proc sp;
    if (server_start(&sp, scn_path, log) != 0)
        return 1;
    int n_cams = 0;
    char cams[MAX_RUNS][40];
    snprintf(cams[n_cams++], sizeof cams[0], "cab");
    for (int i = 0; i < scn.n_vantages && n_cams < MAX_RUNS / 2 - 2; i++)
        snprintf(cams[n_cams++], sizeof cams[0], "%.39s", scn.vantages[i].id);
    snprintf(cams[n_cams++], sizeof cams[0], "follow");
    snprintf(cams[n_cams++], sizeof cams[0], "free");
    /* BENCH_FRAME_CAMERAS=a,b keeps only those cameras (to profile one of them) */
    const char *only = getenv("BENCH_FRAME_CAMERAS");
    if (only && *only) {
        int k = 0;
        for (int i = 0; i < n_cams; i++) {
            size_t len = strlen(cams[i]);
            for (const char *p = only; *p;) {
                const char *e = strchr(p, ',');
                size_t l = e ? (size_t)(e - p) : strlen(p);
                if (l == len && strncmp(p, cams[i], l) == 0) {
                    memmove(cams[k++], cams[i], sizeof cams[0]);
                    break;
                }
                p += l + (e ? 1 : 0);
            }
        }
        n_cams = k;
    }
    double total_s = (seconds + 3) * (n_cams + 1 + starts) + 60;
    pid_t op = -1;
    if (write_script(&scn, script_path, total_s) == 0) {
        char exe[512], conn[64];
        snprintf(exe, sizeof exe, "%s/crane-client", bin_dir);
        snprintf(conn, sizeof conn, "127.0.0.1:%d", sp.port);
        char *oargv[] = {exe,      "--headless", "--connect", conn,        "--code",  sp.op_code,
                         "--name", "bench-op",   "--script",  script_path, "--quiet", NULL};
        op = spawn(oargv, op_err);
    }
    if (op <= 0) {
        fprintf(stderr, "bench_frame: no operator\n");
        stop(sp.pid);
        return 1;
    }
    struct timespec ts = {1, 0};
    nanosleep(&ts, NULL);

    run_result runs[MAX_RUNS];
    int n_runs = 0, failed = 0;
    cpu_sample c0 = cpu_read();
    double ours0 = our_cpu();
    double t0 = mono();
    for (int i = 0; i < n_cams; i++) {
        run_result *r = &runs[n_runs];
        if (run_client(&sp, cams[i], -1, seconds, win_err, r) != 0) {
            failed = 1;
            break;
        }
        n_runs++;
        printf("  camera %-10s frames %5d  frame time p50 %6.2f ms  p95 %6.2f ms  CPU per frame "
               "%5.2f ms (every thread)  connect -> first frame %4.0f ms\n",
               r->camera, r->frames, r->p50, r->p95, r->cpu_ms, r->first_ms);
        fflush(stdout);
    }
    /* 4. the old default, multisampled, on the camera that cost most */
    run_result old;
    int have_old = 0;
    if (!failed && n_runs > 0) {
        int worst = 0;
        for (int i = 1; i < n_runs; i++)
            if (runs[i].p95 > runs[worst].p95)
                worst = i;
        if (run_client(&sp, runs[worst].camera, 4, seconds, win_err, &old) == 0) {
            have_old = 1;
            printf("  camera %-10s with --msaa 4 (the old default): p50 %.2f ms  p95 %.2f ms  "
                   "CPU per frame %.2f ms\n",
                   old.camera, old.p50, old.p95, old.cpu_ms);
        } else {
            failed = 1;
        }
    }
    /* 3. more starts, short */
    int first_runs = n_runs;
    for (int i = 0; i < starts && !failed && n_runs < MAX_RUNS; i++) {
        if (run_client(&sp, NULL, -1, 1.0, win_err, &runs[n_runs]) != 0) {
            failed = 1;
            break;
        }
        n_runs++;
    }
    stop(op);
    stop(sp.pid);
    double elapsed = mono() - t0;
    cpu_sample c1 = cpu_read();
    double ours = our_cpu() - ours0;
    if (failed || first_runs == 0)
        return 1; /* the logs stay for the failure's message */
    const char *tmp[4] = {log, script_path, op_err, win_err};
    for (int i = 0; i < 4; i++)
        unlink(tmp[i]);

    /* The machine's other load while we measured: all busy CPU time minus ours. */
    double hz = (double)sysconf(_SC_CLK_TCK);
    double others_share = c1.total > c0.total ? ((double)(c1.busy - c0.busy) / hz - ours) /
                                                    ((double)(c1.total - c0.total) / hz)
                                              : NAN;
    double worst_p95 = 0, p50s[MAX_RUNS], p95s[MAX_RUNS];
    const char *worst_cam = "";
    for (int i = 0; i < first_runs; i++) {
        p50s[i] = runs[i].p50;
        p95s[i] = runs[i].p95;
        if (runs[i].p95 > worst_p95) {
            worst_p95 = runs[i].p95;
            worst_cam = runs[i].camera;
        }
    }
    double med_p50 = quantile(p50s, first_runs, 0.5), med_p95 = quantile(p95s, first_runs, 0.5);
    /* the start-up steps, each as its own duration per run */
    double firsts[MAX_RUNS], internal[MAX_RUNS], win[MAX_RUNS], ren[MAX_RUNS], warm[MAX_RUNS],
        frame1[MAX_RUNS], wel[MAX_RUNS], snap[MAX_RUNS];
    for (int i = 0; i < n_runs; i++) {
        firsts[i] = runs[i].first_ms;
        internal[i] = runs[i].internal_ms;
        win[i] = runs[i].window_ms;
        ren[i] = runs[i].renderer_ms - runs[i].window_ms;
        warm[i] = runs[i].warm_ms - runs[i].renderer_ms;
        frame1[i] = runs[i].internal_ms - runs[i].warm_ms;
        wel[i] = runs[i].welcome_ms;
        snap[i] = runs[i].snapshot_ms;
    }
    double f50 = quantile(firsts, n_runs, 0.5), fmax = quantile(firsts, n_runs, 1.0);
    printf("  machine: other processes took %.0f %% of the %ld CPUs during the %.0f s of runs "
           "(this benchmark's own processes excluded)%s\n",
           others_share * 100.0, sysconf(_SC_NPROCESSORS_ONLN), elapsed,
           others_share > 0.10 ? ": DISTURBED, the figures are worse than on a quiet machine" : "");
    printf("1. frame time at %d x %d, %d cameras, %.0f s each: worst camera (%s) p95 %.2f ms "
           "(target <= %.0f ms; p95/target %.2f) %s; median over cameras p50 %.2f ms, p95 %.2f "
           "ms; baseline clear + swap p50 %.2f ms%s\n",
           WIDTH, HEIGHT, first_runs, seconds, worst_cam, worst_p95, TARGET_P95_MS,
           worst_p95 / TARGET_P95_MS, verdict(worst_p95, TARGET_P95_MS), med_p50, med_p95, b50,
           have_old ? "" : " (no --msaa 4 run)");
    if (have_old)
        printf("   with --msaa 4 (the old default) on %s: p95 %.2f ms (p95/target %.2f)\n",
               old.camera, old.p95, old.p95 / TARGET_P95_MS);
    printf("2. connect -> first rendered frame (fork of crane-client to the end of the first "
           "session frame's swap), %d starts: median %.0f ms, max %.0f ms (target <= %.0f ms; "
           "median/target %.2f, max/target %.2f) %s\n",
           n_runs, f50, fmax, TARGET_FIRST_FRAME_MS, f50 / TARGET_FIRST_FRAME_MS,
           fmax / TARGET_FIRST_FRAME_MS, verdict(fmax, TARGET_FIRST_FRAME_MS));
    printf("   medians of the client's own steps from windowed_run: first frame at %.0f ms; "
           "display + window and GL context %.0f ms, shaders %.0f ms, warm-up draw %.0f ms, "
           "first frame %.0f ms; meanwhile (helper thread) welcome at %.0f ms, first snapshot "
           "at %.0f ms\n",
           quantile(internal, n_runs, 0.5), quantile(win, n_runs, 0.5), quantile(ren, n_runs, 0.5),
           quantile(warm, n_runs, 0.5), quantile(frame1, n_runs, 0.5), quantile(wel, n_runs, 0.5),
           quantile(snap, n_runs, 0.5));
    return 0;
}
