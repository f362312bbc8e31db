/*
 * bench_record: the recording figures of issue 13, on the s0 tower crane (make bench).
 *
 *  1. Bytes per operating hour, extrapolated to 1,000 hours, for two workloads recorded as
 *     the server records them (the inputs of every physics step, a chunk flushed every
 *     second, hashes every 10 s, keyframes every 120 s):
 *     - keyboard: seed 000's erection cycle (hoist, slew out with trolley taps, lower, set
 *       down, hoist, slew back, lower, rig the next member) with levers at 0 or full, as
 *       keys give them, and a signal person's signal at each phase, repeated for an hour;
 *     - gamepad: the same hour with every lever a smooth stick with a little noise, a new
 *       value every tick (60 Hz), quantised as the wire quantises it.
 *     Targets: keyboard <= 30 MB per 1,000 h, gamepad <= 300 MB per 1,000 h (seed 000's).
 *  2. The time to open the one-hour keyboard recording, and the latency of 100 seeks to
 *     random steps (p50, p99, max), against the baseline of the same seeks re-simulated
 *     from the start without keyframes (measured on a sample, in the same run).
 *     Target p99 <= 50 ms.
 *  3. The recorder's cost in one process: 300 worlds stepped round robin as the server
 *     steps them, with bench_net's lever motions, with a writer each and without (the
 *     figure bench_net measures in the server, without the network's share).
 * Times are CPU time of this process. The recordings go to a temporary folder, removed.
 * BENCH_RECORD_ONLY=cost runs figure 3 alone; BENCH_RECORD_COST_N (300) and
 * BENCH_RECORD_COST_SECONDS (20) set its worlds and seconds per round, and
 * BENCH_RECORD_COST_ROUNDS=on or off makes every round one with writers or without, for a
 * profiler to compare (its ratio then compares like with like).
 */
#define _POSIX_C_SOURCE 200809L
#include "record.h"
#include "sim.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define HOUR_S 3600.0
#define FULL 32767

static double cpu_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double q(int k)
{
    return (double)k / 32767.0;
}

/* The keyboard erection cycle of 150 s: what each key does at time c into the cycle.
 * Axes of the s0 tower crane: 0 slew, 1 trolley, 2 hoist (negative = up). */
static int keyboard(double c, double lever[3], const char **signal_out)
{
    static const struct {
        double t0, t1;
        int slew, trolley, hoist;
        const char *signal;
    } phase[] = {
        {0, 6, 0, 0, -FULL, "HOIST"},        {6, 26, FULL, 0, 0, "SWING_LEFT"},
        {26, 34, 0, FULL, 0, "TROLLEY_OUT"}, {34, 46, 0, 0, FULL, "LOWER"},
        {46, 52, 0, 0, 0, "STOP"}, /* set down, unhook */
        {52, 58, 0, 0, -FULL, "HOIST"},      {58, 78, -FULL, 0, 0, "SWING_RIGHT"},
        {78, 86, 0, -FULL, 0, "TROLLEY_IN"}, {86, 98, 0, 0, FULL, "LOWER"},
        {98, 150, 0, 0, 0, "STOP"}, /* rig the next member */
    };
    int changed = 0;
    for (size_t i = 0; i < sizeof phase / sizeof phase[0]; i++)
        if (c >= phase[i].t0 && c < phase[i].t1) {
            lever[0] = q(phase[i].slew);
            lever[1] = q(phase[i].trolley);
            lever[2] = q(phase[i].hoist);
            /* Taps: a short trolley correction every 5 s while slewing, as an operator
             * lines the load up. */
            if (phase[i].slew && fmod(c - phase[i].t0, 5.0) < 0.4)
                lever[1] = q(phase[i].slew > 0 ? FULL : -FULL);
            if (signal_out && c - phase[i].t0 < 1e-9 + 1.0 / 120)
                *signal_out = phase[i].signal, changed = 1;
        }
    return changed;
}

/* A gamepad's sticks: smooth motions, one value a tick, with uniform noise of +-noise/2
 * (0: a clean stick; 0.02: a worn one whose reading jumps 1 % every tick). */
static void gamepad(double t, uint32_t *seed, double noise_amp, double lever[3])
{
    for (int a = 0; a < 3; a++) {
        *seed = *seed * 1664525u + 1013904223u;
        double noise = ((double)(*seed >> 8) / 16777216.0 - 0.5) * noise_amp;
        double v = 0.7 * sin(2 * M_PI * t / (40.0 + 13 * a) + a) + noise;
        lever[a] = q((int)lround(fmax(-1, fmin(1, v)) * FULL));
    }
}

/* The header the server would write for s0 (no seats: they do not change the figures). */
static rec_header bench_header(const scenario *sc, const char *json)
{
    rec_header h;
    memset(&h, 0, sizeof h);
    h.dt = sc->dt;
    h.tick_hz = 60;
    snprintf(h.build_id, sizeof h.build_id, "bench");
    h.scenario_json = json;
    h.scenario_len = strlen(json);
    return h;
}

/* Records an hour of s0 with one of the workloads; returns the file's size, or -1. */
/* pad 0: the keyboard cycle; otherwise a gamepad with noise of pad_noise. */
static long record_hour(const scenario *sc, const char *json, const char *path, int pad,
                        double pad_noise)
{
    world *w = world_create(sc);
    rec_header h = bench_header(sc, json);
    world_inputs in;
    memset(&in, 0, sizeof in);
    rec_writer *wr = NULL;
    char err[512];
    unlink(path);
    if (!w || rec_writer_open(&wr, path, &h, w, &in, err, sizeof err) != 0) {
        fprintf(stderr, "bench_record: %s\n", err);
        world_destroy(w);
        return -1;
    }
    uint64_t steps = (uint64_t)llround(HOUR_S / sc->dt);
    uint64_t per_s = (uint64_t)llround(1.0 / sc->dt);
    uint32_t seed = 7, seq = 0;
    double lever[3] = {0, 0, 0};
    for (uint64_t k = 0; k < steps; k++) {
        double t = (double)k * sc->dt;
        const char *sig = NULL;
        if (pad) {
            if (k % 2 == 0) /* the client's inputs come at the 60 Hz tick */
                gamepad(t, &seed, pad_noise, lever);
        } else {
            keyboard(fmod(t, 150.0), lever, &sig);
        }
        for (int a = 0; a < 3; a++)
            in.crane[0].lever[a] = lever[a];
        if (sig) {
            rec_event e = {.tick = k, .seq = ++seq, .type = 32 /* signal */};
            snprintf(e.a, sizeof e.a, "ground");
            snprintf(e.b, sizeof e.b, "%s", sig);
            rec_writer_event(wr, &e);
        }
        rec_writer_inputs(wr, k, &in);
        world_step(w, &in, sc->dt);
        int n = 0;
        const sim_event *ev = world_events(w, &n);
        for (int i = 0; i < n; i++) {
            rec_event e = {.tick = ev[i].tick,
                           .seq = ++seq,
                           .type = (uint8_t)ev[i].type,
                           .point = ev[i].point,
                           .value = ev[i].value};
            snprintf(e.a, sizeof e.a, "%s", ev[i].a);
            snprintf(e.b, sizeof e.b, "%s", ev[i].b);
            rec_writer_event(wr, &e);
        }
        rec_writer_after_step(wr, w);
        if ((k + 1) % per_s == 0)
            rec_writer_flush(wr);
    }
    uint64_t bytes = rec_writer_bytes(wr);
    int rc = rec_writer_close(wr, steps);
    world_destroy(w);
    if (rc != 0)
        return -1;
    FILE *f = fopen(path, "rb");
    if (!f)
        return -1;
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    fclose(f);
    (void)bytes;
    return size;
}

/* bench_net's operator bot moves every axis of its crane; the server steps with the
 * lever the client read last, 0-16 ms before the tick (its input rate and the network's
 * jitter), quantised by the wire. */
static double bot_lever(const crane_def *cd, int a, double t, double phase)
{
    double amp = cd->axes[a].kind == AXIS_HOIST ? 0.2 : 0.5;
    return q((int)lround(amp * sin(0.6 * t + phase + 1.3 * a) * FULL));
}

/* CPU seconds to run n worlds for secs simulated seconds round robin (after 2 s not timed),
 * tick by tick (60 Hz, the server's order: inputs, steps, a flush a second), with a writer
 * each when dir is given (opened and closed outside the time measured). *bytes gets the
 * files' sizes. */
static double recorder_round(const scenario *sc, const char *json, world **w, int n,
                             double secs, const char *dir, uint64_t *bytes)
{
    rec_writer **wr = calloc((size_t)n, sizeof *wr);
    world_inputs *in = calloc((size_t)n, sizeof *in);
    double cpu = -1;
    char path[600], err[512];
    if (!wr || !in)
        goto out;
    for (int i = 0; dir && i < n; i++) {
        rec_header h = bench_header(sc, json);
        snprintf(path, sizeof path, "%s/cost%d.crec", dir, i);
        unlink(path);
        if (rec_writer_open(&wr[i], path, &h, w[i], &in[i], err, sizeof err) != 0) {
            fprintf(stderr, "bench_record: %s\n", err);
            goto out;
        }
    }
    int per_tick = (int)lround(1.0 / 60 / sc->dt), ticks = (int)lround(secs * 60);
    if (per_tick < 1)
        per_tick = 1;
    const crane_def *cd = &sc->cranes[0];
    uint32_t seed = 99;
    /* The first 2 s are not timed, as bench_net warms up before it measures: a writer's
     * first data flush makes zstd lay out its tables, once a session. */
    const int warm = 120;
    double t0 = 0;
    for (int t = 0; t < warm + ticks; t++) {
        if (t == warm)
            t0 = cpu_seconds();
        for (int i = 0; i < n; i++) {
            const world_state *st = world_get_state(w[i]);
            seed = seed * 1664525u + 1013904223u;
            double read_at = (double)st->tick * sc->dt - (double)(seed >> 8) / 16777216.0 * 0.016;
            for (int a = 0; a < cd->n_axes; a++)
                in[i].crane[0].lever[a] = bot_lever(cd, a, read_at, 0.37 * i);
            for (int k = 0; k < per_tick; k++) {
                if (wr[i])
                    rec_writer_inputs(wr[i], world_get_state(w[i])->tick, &in[i]);
                world_step(w[i], &in[i], sc->dt);
                if (wr[i])
                    rec_writer_after_step(wr[i], w[i]);
            }
            if (wr[i] && t % 60 == 59)
                rec_writer_flush(wr[i]);
        }
    }
    cpu = cpu_seconds() - t0;
out:
    for (int i = 0; wr && i < n; i++) {
        if (!wr[i])
            continue;
        *bytes += rec_writer_bytes(wr[i]);
        rec_writer_close(wr[i], world_get_state(w[i])->tick);
        snprintf(path, sizeof path, "%s/cost%d.crec", dir, i);
        unlink(path);
    }
    free(wr);
    free(in);
    return cpu;
}

static double env_num(const char *name, double dflt)
{
    const char *v = getenv(name);
    return v && *v ? atof(v) : dflt;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Figure 3; returns 1 when it could not run. */
static int cost_figure(const scenario *sc, const char *json, const char *dir)
{
    /* 3. The recorder's cost, in one process: what bench_net's recorder figure measures in
     * the server, without the network's share of the server's CPU (so the ratio is larger
     * here); rounds with and without writers alternate so the machine's drifts fall on both. */
    enum { COST_ROUNDS = 3 };
    const int COST_N = (int)env_num("BENCH_RECORD_COST_N", 300);
    const double cost_s = env_num("BENCH_RECORD_COST_SECONDS", 20);
    int failures = 0;
    world **ws = COST_N > 0 ? calloc((size_t)COST_N, sizeof *ws) : NULL;
    int made = 0;
    while (ws && made < COST_N && (ws[made] = world_create(sc)))
        made++;
    double on = 0, off = 0;
    uint64_t cost_bytes = 0;
    for (int round = 0; made == COST_N && round < 2 * COST_ROUNDS && on >= 0 && off >= 0;
         round++) {
        const char *mode = getenv("BENCH_RECORD_COST_ROUNDS");
        int on_round = mode && strcmp(mode, "on") == 0    ? 1
                       : mode && strcmp(mode, "off") == 0 ? 0
                                                          : round % 2;
        double c = recorder_round(sc, json, ws, COST_N, cost_s, on_round ? dir : NULL,
                                  &cost_bytes);
        *(round % 2 ? &on : &off) += c < 0 ? -1e9 : c;
    }
    if (made != COST_N || on <= 0 || off <= 0) {
        printf("3. recorder cost in one process: the worlds or the writers failed\n");
        failures++;
    } else {
        printf("3. recorder cost in one process, %d worlds of s0 round robin, every lever moving "
               "(bench_net's bots), %d x %.0f s with writers and without: CPU per "
               "session-second %.1f us / %.1f us = %.3f; %.0f B recorded per session-hour\n",
               COST_N, COST_ROUNDS, cost_s, 1e6 * on / (COST_N * COST_ROUNDS * cost_s),
               1e6 * off / (COST_N * COST_ROUNDS * cost_s), on / off,
               (double)cost_bytes / (COST_N * COST_ROUNDS * cost_s) * 3600);
    }
    for (int i = 0; i < made; i++)
        world_destroy(ws[i]);
    free(ws);
    return failures;
}

int main(int argc, char **argv)
{
    const char *scn_dir = argc > 1 ? argv[1] : "scenarios";
    char path[512], err[1024];
    snprintf(path, sizeof path, "%s/s0-tower-lift.json", scn_dir);
    scenario *sc = calloc(1, sizeof *sc);
    char *json = NULL;
    if (!sc || scenario_load_file(sc, path, NULL, 0, &json, err, sizeof err) != 0 ||
        scenario_load_string(sc, json, strlen(json), path, NULL, NULL, 0, NULL, err, sizeof err) !=
            0) {
        fprintf(stderr, "bench_record: %s\n", err);
        return 1;
    }
    char dir[] = "/tmp/bench_record_XXXXXX";
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    const char *only = getenv("BENCH_RECORD_ONLY");
    if (only && strcmp(only, "cost") == 0) {
        int bad = cost_figure(sc, json, dir);
        rmdir(dir);
        free(json);
        free(sc);
        return bad;
    }
    char kb[600], gp[600];
    snprintf(kb, sizeof kb, "%s/keyboard.crec", dir);
    snprintf(gp, sizeof gp, "%s/gamepad.crec", dir);
    printf("bench_record: s0-tower-lift, one simulated hour per workload, dt %.6f s, chunks "
           "every second, hashes every %d steps, keyframes every %d steps\n",
           sc->dt, REC_HASH_STEPS_DEFAULT, REC_KEYFRAME_STEPS_DEFAULT);
    int failures = 0;
    double t0 = cpu_seconds();
    long kb_bytes = record_hour(sc, json, kb, 0, 0);
    double kb_cpu = cpu_seconds() - t0;
    t0 = cpu_seconds();
    long gp_bytes = record_hour(sc, json, gp, 1, 0);
    double gp_cpu = cpu_seconds() - t0;
    long noisy_bytes = record_hour(sc, json, gp, 1, 0.02);
    if (kb_bytes < 0 || gp_bytes < 0 || noisy_bytes < 0) {
        printf("1. bytes per operating hour: the recordings failed\n");
        return 1;
    }
    double kb_mb = kb_bytes * 1000.0 / 1e6, gp_mb = gp_bytes * 1000.0 / 1e6;
    printf("1. bytes per operating hour, keyboard erection cycle: %ld B/h = %.1f MB per 1,000 h "
           "(target <= 30, ratio %.2f) %s; recorded in %.2f s of CPU\n",
           kb_bytes, kb_mb, kb_mb / 30.0, kb_mb <= 30 ? "MET" : "NOT MET", kb_cpu);
    printf("   gamepad, smooth sticks changing every tick: %ld B/h = %.1f MB per 1,000 h (target "
           "<= 300, seed 000's figure; ratio %.2f) %s; recorded in %.2f s of CPU\n",
           gp_bytes, gp_mb, gp_mb / 300.0, gp_mb <= 300 ? "MET" : "NOT MET", gp_cpu);
    /* The noise of a worn stick is information a lossless recording must keep: uniform over
     * 655 values of k, log2(655) = 9.36 bits per lever, 3 levers at 60 Hz. */
    printf("   gamepad with +-1 %% noise on every reading: %ld B/h = %.1f MB per 1,000 h (no "
           "target; the noise alone is %.1f MB per 1,000 h, ratio %.2f to that floor)\n",
           noisy_bytes, noisy_bytes * 1000.0 / 1e6, 3 * 60 * 3600 * log2(655.0) / 8 * 1000 / 1e6,
           noisy_bytes / (3 * 60 * 3600 * log2(655.0) / 8));

    /* 2. Open and seek. */
    rec_reader *r = NULL;
    rec_player *p = NULL;
    t0 = cpu_seconds();
    int rc = rec_reader_open(&r, kb, NULL, err, sizeof err);
    if (rc == 0)
        rc = rec_player_create(&p, r, err, sizeof err);
    double open_s = cpu_seconds() - t0;
    if (rc != 0) {
        printf("2. seek: cannot open the recording: %s\n", err);
        return 1;
    }
    const rec_info *info = rec_reader_info(r);
    enum { SEEKS = 100, BASELINE = 5 };
    double lat[SEEKS];
    uint64_t steps[SEEKS];
    uint32_t seed = 12345;
    for (int i = 0; i < SEEKS; i++) {
        seed = seed * 1664525u + 1013904223u;
        steps[i] = info->first_step + (uint64_t)((double)seed / 4294967296.0 *
                                                 (double)(info->last_step - info->first_step));
    }
    for (int i = 0; i < SEEKS; i++) {
        t0 = cpu_seconds();
        if (rec_player_seek(p, steps[i]) != 0)
            failures++;
        lat[i] = cpu_seconds() - t0;
    }
    qsort(lat, SEEKS, sizeof lat[0], cmp_double);
    double p50 = lat[SEEKS / 2], p99 = lat[(SEEKS * 99) / 100], max = lat[SEEKS - 1];
    /* Baseline: the same kind of seek without keyframes, re-simulated from step 0. */
    double base = 0;
    for (int i = 0; i < BASELINE; i++) {
        rec_player_seek(p, info->first_step);
        t0 = cpu_seconds();
        rec_step_result res;
        while (rec_player_step_now(p) < steps[i] && rec_player_advance(p, &res) == 0) {
        }
        base += cpu_seconds() - t0;
    }
    base /= BASELINE;
    printf("2. open a one-hour recording (%ld B, %d keyframes, %d events): %.1f ms\n", kb_bytes,
           info->n_keyframes, info->n_events, 1e3 * open_s);
    printf("   seek to %d random steps: p50 %.1f ms, p99 %.1f ms, max %.1f ms (target p99 <= 50 "
           "ms, ratio %.2f) %s; baseline without keyframes (re-simulated from the start, mean of "
           "%d): %.0f ms, %.0fx slower\n",
           SEEKS, 1e3 * p50, 1e3 * p99, 1e3 * max, 1e3 * p99 / 50.0,
           1e3 * p99 <= 50 ? "MET" : "NOT MET", BASELINE, 1e3 * base, base / p50);

    failures += cost_figure(sc, json, dir);

    rec_player_destroy(p);
    rec_reader_close(r);
    unlink(kb);
    unlink(gp);
    rmdir(dir);
    free(json);
    free(sc);
    return failures ? 1 : 0;
}
