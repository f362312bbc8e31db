/*
 * test_record.c: the recording format (record/). A recorded run of s0-tower-lift, driven by
 * its script with a wind change and a reset mixed in, replays bit for bit: the player's
 * world_hash() equals the original's at every step, with the default intervals and with
 * many keyframes; a seek lands on the same state as playing there from the start; gamepad
 * levers (a new multiple of 1/32767 every step) and raw doubles come back exactly. Damage:
 * truncation anywhere, a flipped byte, a wrong version, an unclosed file, write errors.
 * Runs from the repository root (CTest sets the working directory); files go to a
 * directory made by mkdtemp() under /tmp and removed at the end.
 */
#define _POSIX_C_SOURCE 200809L
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include "record.h"

#include <dirent.h>
#include <errno.h>
#include <inttypes.h>
#include <malloc.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#define S0 "scenarios/s0-tower-lift.json"
#define S0_SCRIPT "scenarios/s0-tower-lift.script"

/* Loaded once for every test. */
static struct {
    scenario *s;
    char *json;
    size_t json_len;
    char *script_text;
    size_t script_len;
    char dir[64];
    int n_files;
} fx;

static int setup(void **state)
{
    (void)state;
    char err[512];
    fx.s = calloc(1, sizeof *fx.s);
    if (!fx.s || scenario_load_file(fx.s, S0, NULL, 0, &fx.json, err, sizeof err) != 0) {
        print_error("%s\n", err);
        return -1;
    }
    fx.json_len = strlen(fx.json);
    fx.script_text = sim_read_file(S0_SCRIPT, SIM_FILE_MAX, &fx.script_len);
    snprintf(fx.dir, sizeof fx.dir, "/tmp/test_record.XXXXXX");
    if (!fx.script_text || !mkdtemp(fx.dir))
        return -1;
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    DIR *d = opendir(fx.dir);
    if (d) {
        struct dirent *e;
        char p[512];
        while ((e = readdir(d)) != NULL) {
            if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
                continue;
            snprintf(p, sizeof p, "%s/%s", fx.dir, e->d_name);
            unlink(p);
        }
        closedir(d);
        rmdir(fx.dir);
    }
    free(fx.s);
    free(fx.json);
    free(fx.script_text);
    return 0;
}

/* A fresh file name in the test directory. */
static void new_path(char *buf, size_t n, const char *tag)
{
    snprintf(buf, n, "%s/%02d-%s.rec", fx.dir, fx.n_files++, tag);
}

static uint8_t *read_all(const char *path, size_t *len)
{
    uint8_t *b = (uint8_t *)sim_read_file(path, 1u << 30, len);
    assert_non_null(b);
    return b;
}

static void write_all(const char *path, const uint8_t *b, size_t n)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(b, 1, n, f), n);
    assert_int_equal(fclose(f), 0);
}

/* ------------------------------------------------------------------------------------------
 * A recorded run: s0 driven by its script, as a session would feed a writer.
 */
enum { LEVERS_SCRIPT = 0, LEVERS_GAMEPAD = 1, LEVERS_WIRE = 2, LEVERS_JITTER = 3, LEVERS_TICK = 4 };

typedef struct {
    uint32_t hash_steps, keyframe_steps; /* 0: the defaults */
    int steps;                           /* steps to run; 0 = to the script's end */
    int levers;
    int64_t wind_step, reset_step; /* -1: none */
    int flush_every;               /* steps between flushes */
    int leave_open;                /* return the writer unclosed in *open_writer */
    int signal_every;              /* a signal person's event every so many steps (0: none) */
    uint64_t start_tick;           /* the world starts at this tick */
    /* results: hash[i] is world_hash() at tick start_tick + i, inputs[i] what step i used */
    uint64_t *hash;
    world_inputs *inputs;
    int n;
    int n_events;
    uint64_t bytes;
    rec_writer *open_writer;
} run;

static void run_defaults(run *r)
{
    memset(r, 0, sizeof *r);
    r->wind_step = r->reset_step = -1;
    r->flush_every = 120;
}

static rec_header s0_header(uint32_t hash_steps, uint32_t keyframe_steps)
{
    rec_header h;
    memset(&h, 0, sizeof h);
    h.protocol_version = 3;
    snprintf(h.build_id, sizeof h.build_id, "test-build");
    h.session_id = 42;
    h.start_unix_ms = 1700000000123ull;
    h.tick_hz = 60;
    h.dt = fx.s->dt;
    h.keyframe_steps = keyframe_steps;
    h.hash_steps = hash_steps;
    h.n_seats = 2;
    h.seats[0] = (rec_seat){.role = 1, .crane = 0, .capacity = 1};
    h.seats[1] = (rec_seat){.role = 3, .crane = -1, .capacity = 4};
    h.scenario_json = fx.json;
    h.scenario_len = fx.json_len;
    return h;
}

static void record_run(const char *path, run *r)
{
    script sc;
    char err[512];
    memset(&sc, 0, sizeof sc);
    assert_int_equal(
        script_parse(&sc, fx.script_text, fx.script_len, S0_SCRIPT, fx.s, err, sizeof err), 0);
    world *w = world_create(fx.s);
    assert_non_null(w);
    if (r->start_tick) {
        world_state st = *world_get_state(w);
        st.tick = r->start_tick;
        world_set_state(w, &st);
    }
    const double dt = fx.s->dt;
    int n = r->steps ? r->steps : (int)ceil(sc.cmd[sc.n - 1].t / dt);
    r->hash = calloc((size_t)n + 1, sizeof *r->hash);
    r->inputs = calloc((size_t)n + 1, sizeof *r->inputs);
    assert_non_null(r->hash);
    assert_non_null(r->inputs);
    rec_header h = s0_header(r->hash_steps, r->keyframe_steps);
    world_inputs in;
    memset(&in, 0, sizeof in);
    rec_writer *wr = NULL;
    int rc = rec_writer_open(&wr, path, &h, w, &in, err, sizeof err);
    if (rc)
        print_error("%s\n", err);
    assert_int_equal(rc, 0);
    r->hash[0] = world_hash(w);
    uint32_t seq = 0, rnd = 12345;
    double held[3] = {0, 0, 0}; /* the jittered sticks' last reading */
    for (int i = 0; i < n; i++) {
        const uint64_t step = world_get_state(w)->tick;
        if ((int64_t)i == r->wind_step) {
            rec_op op = {.kind = REC_OP_WIND,
                         .wind = {.speed_mps = 9.5,
                                  .direction_rad = 0.7,
                                  .gust_amp_mps = 3,
                                  .gust_period_s = 6.5,
                                  .air_density = 1.225,
                                  /* the gust profiles travel in the op too (kind 5) */
                                  .turb_sigma_mps = 1.5,
                                  .turb_length_m = 340.2,
                                  .turb_seed = 77,
                                  .gust_start_s = 1.0,
                                  .gust_rise_s = 0.5,
                                  .gust_peak_mps = 6,
                                  .gust_duration_s = 3}};
            rec_writer_op(wr, step, &op);
            world_set_wind(w, &op.wind);
        }
        if ((int64_t)i == r->reset_step) {
            rec_op op = {.kind = REC_OP_RESET};
            rec_writer_op(wr, step, &op);
            world_reset(w);
            world_state st = *world_get_state(w);
            st.tick = step;
            world_set_state(w, &st);
        }
        script_play(&sc, world_get_state(w)->t + 0.5 * dt, &in, NULL, NULL, 0);
        if (r->levers == LEVERS_GAMEPAD) {
            /* A stick that moves every step, quantised as the wire quantises it. */
            in.crane[0].lever[0] = (double)(int)(20000 * sin(i * 0.013)) / 32767.0;
            in.crane[0].lever[1] = (double)(int)(9000 * sin(i * 0.007 + 1)) / 32767.0;
            in.crane[0].lever[2] = (double)(int)(32767 * sin(i * 0.02)) / 32767.0;
        }
        if (r->levers == LEVERS_JITTER || (r->levers == LEVERS_TICK && i % 2 == 0)) {
            /* bench_net's bots: slow sticks that the server reads 0-16 ms late (TICK: one
             * stick, read once a 60 Hz tick, every other step, as a server reads them). */
            rnd = rnd * 1664525u + 1013904223u;
            double t = i * dt - (double)(rnd >> 8) / 16777216.0 * 0.016;
            for (int a = 0; a < 3; a++)
                held[a] = (double)lround(16383 * sin(0.6 * t + 1.3 * a)) / 32767.0;
        }
        if (r->levers == LEVERS_JITTER || r->levers == LEVERS_TICK)
            for (int a = 0; a < SIM_MAX_AXES; a++)
                in.crane[0].lever[a] = a == 0 || (a < 3 && r->levers == LEVERS_JITTER) ? held[a]
                                                                                       : 0.0;
        if (r->levers == LEVERS_WIRE) /* the script as a client would send it */
            for (int a = 0; a < SIM_MAX_AXES; a++)
                in.crane[0].lever[a] = (double)lround(in.crane[0].lever[a] * 32767) / 32767.0;
        r->inputs[i] = in;
        rec_writer_inputs(wr, step, &in);
        world_step(w, &in, dt);
        rec_writer_after_step(wr, w);
        r->hash[i + 1] = world_hash(w);
        int ne = 0;
        const sim_event *ev = world_events(w, &ne);
        for (int k = 0; k < ne; k++) {
            rec_event e;
            memset(&e, 0, sizeof e);
            e.tick = ev[k].tick;
            e.seq = ++seq;
            e.type = (uint8_t)ev[k].type;
            snprintf(e.a, sizeof e.a, "%s", ev[k].a);
            snprintf(e.b, sizeof e.b, "%s", ev[k].b);
            e.point = ev[k].point;
            e.value = ev[k].value;
            rec_writer_event(wr, &e);
        }
        r->n_events += ne;
        if (r->signal_every && i % r->signal_every == 0) {
            static const char *const names[] = {"HOIST", "SWING_LEFT", "STOP", "LOWER"};
            rec_event e = {.tick = world_get_state(w)->tick, .seq = ++seq, .type = 32};
            snprintf(e.a, sizeof e.a, "%s", i % 3 ? "ground" : "platform");
            snprintf(e.b, sizeof e.b, "%s", names[(i / r->signal_every) % 4]);
            rec_writer_event(wr, &e);
            r->n_events++;
        }
        if ((i + 1) % r->flush_every == 0)
            assert_int_equal(rec_writer_flush(wr), 0);
    }
    r->n = n;
    assert_int_equal(rec_writer_error(wr, err, sizeof err), 0);
    if (r->leave_open) {
        assert_int_equal(rec_writer_flush(wr), 0);
        r->bytes = rec_writer_bytes(wr);
        r->open_writer = wr;
    } else {
        r->bytes = rec_writer_bytes(wr);
        assert_int_equal(rec_writer_close(wr, r->start_tick + (uint64_t)n), 0);
        struct stat sb;
        assert_int_equal(stat(path, &sb), 0);
        r->bytes = (uint64_t)sb.st_size;
    }
    world_destroy(w);
    script_free(&sc);
}

static void run_free(run *r)
{
    free(r->hash);
    free(r->inputs);
}

static rec_reader *open_ok(const char *path)
{
    rec_reader *rd = NULL;
    char err[512];
    int rc = rec_reader_open(&rd, path, "test-build", err, sizeof err);
    if (rc)
        print_error("%s\n", err);
    assert_int_equal(rc, 0);
    assert_string_equal(err, "");
    return rd;
}

static rec_player *player_ok(rec_reader *rd)
{
    rec_player *p = NULL;
    char err[512];
    int rc = rec_player_create(&p, rd, err, sizeof err);
    if (rc)
        print_error("%s\n", err);
    assert_int_equal(rc, 0);
    return p;
}

/* Plays from where the player is to its last step; every step's hash must be the
 * original's. Returns the events the player reported. */
static int play_to_end(rec_player *p, const run *r)
{
    int events = 0;
    rec_step_result res;
    uint64_t first = r->start_tick;
    while (rec_player_advance(p, &res) == 0) {
        uint64_t now = rec_player_step_now(p);
        const world *w = rec_player_world(p);
        assert_in_range(now, first + 1, first + (uint64_t)r->n);
        assert_int_equal(world_get_state(w)->tick, now);
        if (world_hash(w) != r->hash[now - first])
            fail_msg("step %" PRIu64 ": hash %016" PRIx64 ", the original's %016" PRIx64, now,
                     world_hash(w), r->hash[now - first]);
        if (res.hash_checked)
            assert_int_equal(res.diverged, 0);
        for (int k = 0; k < res.n_events; k++)
            assert_int_equal(res.events[k].tick, now);
        events += res.n_events;
    }
    return events;
}

/* Plays every step of r from the start: each uses the inputs recorded for it and reaches
 * the original's hash. */
static void play_inputs_exactly(rec_player *p, const run *r)
{
    rec_step_result res;
    for (int i = 0; i < r->n; i++) {
        assert_int_equal(rec_player_advance(p, &res), 0);
        if (memcmp(rec_player_inputs(p), &r->inputs[i], sizeof(world_inputs)) != 0)
            fail_msg("step %d: the inputs differ from the recorded ones", i);
        assert_int_equal(world_hash(rec_player_world(p)), r->hash[i + 1]);
    }
    assert_int_equal(rec_player_divergences(p), 0);
}

/* ------------------------------------------------------------------------------------------
 * Replay
 */

static void check_replay(run *r, const char *tag)
{
    char path[256];
    new_path(path, sizeof path, tag);
    record_run(path, r);
    rec_reader *rd = open_ok(path);
    const rec_info *info = rec_reader_info(rd);
    printf("%s: %d steps, %" PRIu64 " bytes, %d chunks, %d keyframes, %d hashes, %d inputs, "
           "%d ops, %d events\n",
           tag, r->n, r->bytes, info->n_chunks, info->n_keyframes, info->n_hashes, info->n_inputs,
           info->n_ops, info->n_events);
    assert_int_equal(info->closed, 1);
    assert_int_equal(info->damaged, 0);
    assert_int_equal(info->other_build, 0);
    assert_int_equal(info->first_step, 0);
    assert_int_equal(info->last_step, (uint64_t)r->n);
    assert_int_equal(info->n_events, r->n_events);
    assert_int_equal(info->file_bytes, r->bytes);
    uint32_t hs = r->hash_steps ? r->hash_steps : REC_HASH_STEPS_DEFAULT;
    uint32_t ks = r->keyframe_steps ? r->keyframe_steps : REC_KEYFRAME_STEPS_DEFAULT;
    assert_int_equal(info->n_hashes, r->n / (int)hs);
    assert_int_equal(info->n_keyframes, 1 + r->n / (int)ks);
    rec_player *p = player_ok(rd);
    assert_int_equal(rec_player_step_now(p), 0);
    assert_int_equal(world_hash(rec_player_world(p)), r->hash[0]);
    int events = play_to_end(p, r);
    assert_int_equal(rec_player_step_now(p), (uint64_t)r->n);
    assert_int_equal(rec_player_divergences(p), 0);
    assert_int_equal(events, r->n_events);
    rec_step_result res;
    assert_int_equal(rec_player_advance(p, &res), REC_ERANGE);
    rec_player_destroy(p);
    rec_reader_close(rd);
}

static void test_a_recorded_lift_with_wind_and_a_reset_replays_bit_identically(void **state)
{
    (void)state;
    run r;
    run_defaults(&r);
    r.wind_step = 3000;
    r.reset_step = 7000;
    r.signal_every = 500;
    check_replay(&r, "s0-default");
    run_free(&r);
}

static void test_many_keyframes_and_hashes_replay_bit_identically(void **state)
{
    (void)state;
    run r;
    run_defaults(&r);
    r.hash_steps = 50;
    r.keyframe_steps = 300;
    r.wind_step = 1234;
    r.reset_step = 4321;
    check_replay(&r, "s0-dense");
    run_free(&r);
}

static void test_the_recording_of_the_s0_script_is_small(void **state)
{
    (void)state;
    uint64_t bytes[2];
    for (int wire = 0; wire < 2; wire++) {
        run r;
        run_defaults(&r);
        r.levers = wire ? LEVERS_WIRE : LEVERS_SCRIPT;
        char path[256];
        new_path(path, sizeof path, wire ? "s0-wire" : "s0-script");
        record_run(path, &r);
        rec_reader *rd = open_ok(path);
        const rec_info *info = rec_reader_info(rd);
        printf("s0 script%s, %.1f s: %" PRIu64 " bytes (%d chunks, %d keyframes, %d input "
               "records)\n",
               wire ? " with levers quantised as on the wire" : "", r.n * fx.s->dt, r.bytes,
               info->n_chunks, info->n_keyframes, info->n_inputs);
        bytes[wire] = r.bytes;
        rec_reader_close(rd);
        run_free(&r);
    }
    /* 105 s of a scripted lift: a header with the compressed scenario (about 1.9 kB), one
     * keyframe, ten hashes, and the levers of 49 s of ramps, which change every step: 11
     * bytes each as the script's raw doubles, one or two as k / 32767. */
    assert_in_range(bytes[0], 20000, 60000);
    assert_in_range(bytes[1], 3000, bytes[0] / 2);
}

/* A change the writer was not told of (here the wind, set without its operation) shows at
 * the next stored hash, and is counted once however often the player passes it. */
static void test_an_unrecorded_change_shows_as_a_divergence(void **state)
{
    (void)state;
    char path[256], err[256];
    new_path(path, sizeof path, "diverge");
    world *w = world_create(fx.s);
    rec_header h = s0_header(100, 1000);
    rec_writer *wr = NULL;
    assert_int_equal(rec_writer_open(&wr, path, &h, w, NULL, err, sizeof err), 0);
    for (int i = 0; i < 1000; i++) {
        if (i == 250) {
            wind_def wind = {.speed_mps = 15, .direction_rad = 1, .air_density = 1.225};
            world_set_wind(w, &wind);
        }
        world_step(w, NULL, fx.s->dt);
        rec_writer_after_step(wr, w);
    }
    assert_int_equal(rec_writer_close(wr, 1000), 0);
    world_destroy(w);
    rec_reader *rd = open_ok(path);
    rec_player *p = player_ok(rd);
    rec_step_result res;
    int checked = 0, diverged = 0;
    uint64_t first_bad = 0;
    while (rec_player_advance(p, &res) == 0) {
        checked += res.hash_checked;
        if (res.diverged) {
            assert_int_not_equal(res.expected, res.actual);
            assert_int_equal(res.actual, world_hash(rec_player_world(p)));
            if (!diverged++)
                first_bad = rec_player_step_now(p);
        }
    }
    assert_int_equal(checked, 10); /* at 100, 200, ..., 1000 */
    assert_int_equal(first_bad, 300);
    assert_int_equal(rec_player_divergences(p), diverged);
    assert_int_equal(rec_player_seek(p, 0), 0);
    while (rec_player_advance(p, &res) == 0)
        ;
    assert_int_equal(rec_player_divergences(p), diverged);
    rec_player_destroy(p);
    rec_reader_close(rd);
}

static void test_the_header_comes_back_as_written(void **state)
{
    (void)state;
    run r;
    run_defaults(&r);
    r.steps = 240;
    r.hash_steps = 100;
    r.keyframe_steps = 200;
    char path[256];
    new_path(path, sizeof path, "header");
    record_run(path, &r);
    rec_reader *rd = open_ok(path);
    const rec_header *h = rec_reader_header(rd);
    assert_int_equal(h->format_version, REC_FORMAT_VERSION);
    assert_int_equal(h->protocol_version, 3);
    assert_string_equal(h->build_id, "test-build");
    assert_int_equal(h->state_size, sizeof(world_state));
    assert_int_equal(h->session_id, 42);
    assert_int_equal(h->start_unix_ms, 1700000000123ull);
    assert_string_equal(h->parent, "");
    assert_dbl_eq(h->tick_hz, 60.0);
    assert_memory_equal(&h->dt, &fx.s->dt, sizeof h->dt);
    assert_int_equal(h->keyframe_steps, 200);
    assert_int_equal(h->hash_steps, 100);
    assert_int_equal(h->n_seats, 2);
    assert_int_equal(h->seats[1].role, 3);
    assert_int_equal(h->seats[1].crane, -1);
    assert_int_equal(h->seats[1].capacity, 4);
    assert_int_equal(h->scenario_len, fx.json_len);
    assert_string_equal(h->scenario_json, fx.json);
    rec_reader_close(rd);
    /* Another build reads it with a warning. */
    char err[256];
    assert_int_equal(rec_reader_open(&rd, path, "other-build", err, sizeof err), 0);
    assert_int_equal(rec_reader_info(rd)->other_build, 1);
    rec_reader_close(rd);
    run_free(&r);
}

/* ------------------------------------------------------------------------------------------
 * Seek
 */

static void test_seek_then_play_equals_playing_from_the_start(void **state)
{
    (void)state;
    run r;
    run_defaults(&r);
    r.wind_step = 2000;
    r.reset_step = 9000;
    char path[256];
    new_path(path, sizeof path, "seek");
    record_run(path, &r);
    rec_reader *rd = open_ok(path);
    rec_player *p = player_ok(rd);
    const uint64_t T = (uint64_t)r.n - 7;
    /* Forwards, backwards, onto a keyframe and a reset, at the ends; fresh and after the
     * player has been everywhere (its marks then help). */
    const uint64_t ts[] = {0,    1,   1199,  1200, 1201, 8999, 9000,         9001,
                           5000, 300, 12000, T,    6001, 2,    (uint64_t)r.n};
    for (int pass = 0; pass < 2; pass++)
        for (size_t i = 0; i < sizeof ts / sizeof ts[0]; i++) {
            assert_int_equal(rec_player_seek(p, ts[i]), 0);
            assert_int_equal(rec_player_step_now(p), ts[i]);
            if (world_hash(rec_player_world(p)) != r.hash[ts[i]])
                fail_msg("seek to %" PRIu64 " (pass %d): not the recorded state", ts[i], pass);
            /* The inputs in effect are those the original used last. */
            if (ts[i] > 0 &&
                memcmp(rec_player_inputs(p), &r.inputs[ts[i] - 1], sizeof(world_inputs)) != 0)
                fail_msg("seek to %" PRIu64 " (pass %d): not the inputs in effect", ts[i], pass);
            if (ts[i] <= T) {
                rec_step_result res;
                while (rec_player_step_now(p) < T)
                    assert_int_equal(rec_player_advance(p, &res), 0);
                assert_int_equal(world_hash(rec_player_world(p)), r.hash[T]);
            }
        }
    assert_int_equal(rec_player_divergences(p), 0);
    assert_int_equal(rec_player_seek(p, (uint64_t)r.n + 1), REC_ERANGE);
    assert_int_equal(rec_player_step_now(p), (uint64_t)r.n); /* unchanged */
    rec_player_destroy(p);
    rec_reader_close(rd);
    run_free(&r);
}

/* ------------------------------------------------------------------------------------------
 * Levers
 */

static void test_gamepad_levers_and_raw_doubles_replay_exactly(void **state)
{
    (void)state;
    for (int mode = 0; mode < 2; mode++) {
        run r;
        run_defaults(&r);
        r.levers = mode ? LEVERS_GAMEPAD : LEVERS_SCRIPT;
        r.steps = 6000;
        char path[256];
        new_path(path, sizeof path, mode ? "gamepad" : "ramps");
        record_run(path, &r);
        int quantised = 0, raw = 0;
        for (int i = 0; i < r.n; i++)
            for (int a = 0; a < 3; a++) {
                double v = r.inputs[i].crane[0].lever[a];
                int k = (int)lround(v * 32767.0);
                if ((double)k / 32767.0 == v)
                    quantised++;
                else
                    raw++;
            }
        rec_reader *rd = open_ok(path);
        rec_player *p = player_ok(rd);
        printf("%s: %" PRIu64 " bytes for %d steps (%d quantised lever values, %d raw), %d "
               "input records\n",
               mode ? "gamepad" : "script ramps", r.bytes, r.n, quantised, raw,
               rec_reader_info(rd)->n_inputs);
        /* Smooth sticks every step go as predicted levers through the data stream: 13.2 kB
         * for these 50 s; with first-order steps (form 0) they took 33 kB. */
        if (mode)
            assert_in_range(r.bytes, 2000, 20000);
        if (mode)
            assert_int_equal(raw, 0);
        else
            assert_in_range(raw, 100, 3 * r.n); /* the ramps are not multiples of 1/32767 */
        play_inputs_exactly(p, &r);
        rec_player_destroy(p);
        rec_reader_close(rd);
        run_free(&r);
    }
}

/* The data stream is skipped where it does not pay: records as random as their bytes go
 * plain, with one chunk through the stream now and then to see whether that changed; a
 * smooth stick's chunks all go through it. Either way the inputs come back exactly. */
static void test_chunks_that_do_not_compress_skip_the_data_stream(void **state)
{
    (void)state;
    static const char *const names[] = {"jittered", "smooth", "jittered once a tick"};
    for (int mode = 0; mode < 3; mode++) {
        run r;
        run_defaults(&r);
        r.levers = mode == 0 ? LEVERS_JITTER : mode == 1 ? LEVERS_GAMEPAD : LEVERS_TICK;
        r.steps = 14400; /* 120 s, a chunk a second */
        char path[256];
        new_path(path, sizeof path, mode == 1 ? "smooth" : "jitter");
        record_run(path, &r);
        rec_reader *rd = open_ok(path);
        const rec_info *info = rec_reader_info(rd);
        /* Every chunk but the keyframes and the index is a data chunk of one second. */
        int n_data = info->n_chunks - info->n_keyframes - 1;
        printf("%s levers: %" PRIu64 " bytes, %d data chunks, %d of them plain\n", names[mode],
               r.bytes, n_data, info->n_plain_data);
        assert_int_equal(n_data, r.steps / r.flush_every);
        if (mode == 1) {
            assert_int_equal(info->n_plain_data, 0);
        } else if (mode == 2) {
            /* A server's chunks of such levers, about 250 bytes: the stream saves a tenth of
             * them (less than the quarter it must), so after the first few they skip it as
             * the larger ones do. */
            assert_in_range(info->n_plain_data, n_data / 2, n_data - 1);
        } else {
            /* Runs of 4, 8, ... plain chunks after the first and after each retry that does
             * not pay (a retry that pays starts the runs again): most chunks skip the
             * stream, and at least the first goes through it. */
            assert_in_range(info->n_plain_data, n_data / 2, n_data - 1);
            /* A record a step: its head, the step and the mask (3 bytes, or an `again` byte),
             * and one or two bytes per lever. */
            assert_in_range(r.bytes, (uint64_t)r.steps * 4, (uint64_t)r.steps * 10);
        }
        rec_player *p = player_ok(rd);
        play_inputs_exactly(p, &r);
        rec_player_destroy(p);
        rec_reader_close(rd);
        run_free(&r);
    }
}

static void test_events_come_back_with_their_ticks_texts_and_numbers(void **state)
{
    (void)state;
    char path[256], err[256];
    new_path(path, sizeof path, "events");
    world *w = world_create(fx.s);
    rec_header h = s0_header(0, 0);
    rec_writer *wr = NULL;
    assert_int_equal(rec_writer_open(&wr, path, &h, w, NULL, err, sizeof err), 0);
    rec_event e[4];
    memset(e, 0, sizeof e);
    e[0] = (rec_event){.tick = 5,
                       .seq = 1,
                       .type = 0,
                       .a = "TC1/jib",
                       .b = "building",
                       .point = {1.5, -2, 3e10},
                       .value = 0.75};
    e[1] = (rec_event){.tick = 5, .seq = 2, .type = 40, .a = "HOIST"};
    e[2] = (rec_event){.tick = 9, .seq = 7, .type = 2, .value = -0.0};
    memset(e[3].a, 'x', sizeof e[3].a - 1); /* the longest texts */
    memset(e[3].b, 'y', sizeof e[3].b - 1);
    e[3].tick = 4; /* stamped before events already filed: kept with its own tick */
    e[3].seq = 3;
    world_step(w, NULL, fx.s->dt);
    for (int i = 0; i < 3; i++)
        rec_writer_event(wr, &e[i]);
    rec_writer_event(wr, &e[3]);
    assert_int_equal(rec_writer_close(wr, 10), 0);
    world_destroy(w);
    rec_reader *rd = open_ok(path);
    int n = 0;
    const rec_event *got = rec_reader_events(rd, &n);
    assert_int_equal(n, 4);
    /* Ascending tick: the late one first. */
    const int order[4] = {3, 0, 1, 2};
    for (int i = 0; i < 4; i++) {
        const rec_event *a = &got[i], *b = &e[order[i]];
        assert_int_equal(a->tick, b->tick);
        assert_int_equal(a->seq, b->seq);
        assert_int_equal(a->type, b->type);
        assert_string_equal(a->a, b->a);
        assert_string_equal(a->b, b->b);
        assert_memory_equal(&a->point, &b->point, sizeof a->point);
        assert_memory_equal(&a->value, &b->value, sizeof a->value);
    }
    rec_reader_close(rd);
}

/* ------------------------------------------------------------------------------------------
 * Damage
 */

/* A small recording with many chunks for the damage tests. */
static void small_recording(const char *tag, char *path, size_t n, run *r)
{
    run_defaults(r);
    r->steps = 2400;
    r->hash_steps = 50;
    r->keyframe_steps = 300;
    r->flush_every = 60;
    r->wind_step = 500;
    new_path(path, n, tag);
    record_run(path, r);
}

/* Opens bytes that are some damaged form of r's recording: if it opens, it must say it is
 * damaged or unclosed, and what it keeps must replay without a divergence. Returns the rc. */
static int open_damaged(const uint8_t *b, size_t n, const run *r, rec_info *out, char *err,
                        size_t errlen)
{
    rec_reader *rd = NULL;
    int rc = rec_reader_open_mem(&rd, b, n, "damaged.rec", NULL, err, errlen);
    if (rc) {
        assert_null(rd);
        assert_in_range(rc, REC_ECORRUPT, REC_EFORMAT); /* -6 .. -4 */
        assert_contains(err, "damaged.rec: offset ");
        return rc;
    }
    const rec_info *info = rec_reader_info(rd);
    *out = *info;
    assert_int_equal(info->closed, 0);
    assert_in_range(info->last_step, 0, (uint64_t)r->n);
    if (info->damaged)
        assert_contains(info->damage, "offset ");
    rec_player *p = NULL;
    char perr[512];
    int prc = rec_player_create(&p, rd, perr, sizeof perr);
    if (info->n_keyframes == 0) {
        assert_int_equal(prc, REC_ECORRUPT);
    } else {
        assert_int_equal(prc, 0);
        play_to_end(p, r);
        assert_int_equal(rec_player_step_now(p), info->last_step);
        assert_int_equal(rec_player_divergences(p), 0);
    }
    rec_player_destroy(p);
    rec_reader_close(rd);
    return 0;
}

static void test_a_file_truncated_anywhere_keeps_its_intact_prefix(void **state)
{
    (void)state;
    run r;
    char path[256], err[512];
    small_recording("truncate", path, sizeof path, &r);
    size_t len;
    uint8_t *b = read_all(path, &len);
    int refused = 0, opened = 0, damaged = 0;
    uint64_t prev_last = 0;
    for (size_t cut = 0; cut < len; cut += 37) {
        rec_info info;
        int rc = open_damaged(b, cut, &r, &info, err, sizeof err);
        if (rc) {
            refused++;
            assert_int_equal(opened, 0); /* only the header's cuts are refused */
            continue;
        }
        opened++;
        damaged += info.damaged;
        assert_ge(info.last_step, prev_last); /* a longer prefix never keeps less */
        prev_last = info.last_step;
    }
    printf("%zu bytes cut every 37: %d refused (header), %d opened (%d damaged), last %" PRIu64
           "\n",
           len, refused, opened, damaged, prev_last);
    assert_in_range(refused, 1, opened);
    assert_in_range(damaged, opened / 2, opened);
    assert_in_range(prev_last, (uint64_t)r.n - 120, (uint64_t)r.n);
    free(b);
    run_free(&r);
}

/* "offset N, chunk K: ..." -> N and K. */
static void damage_place(const char *msg, size_t *off, int *chunk)
{
    unsigned long long o = 0;
    int k = -1;
    if (sscanf(msg, "offset %llu, chunk %d:", &o, &k) != 2)
        fail_msg("no place in '%s'", msg);
    *off = (size_t)o;
    *chunk = k;
}

static void test_a_flipped_byte_ends_the_recording_at_its_chunk(void **state)
{
    (void)state;
    run r;
    char path[256], err[512];
    small_recording("flip", path, sizeof path, &r);
    size_t len;
    uint8_t *b = read_all(path, &len);
    int header = 0, chunks = 0;
    for (size_t at = 13; at < len; at += 101) {
        b[at] ^= 0x10;
        rec_info info;
        int rc = open_damaged(b, len, &r, &info, err, sizeof err);
        if (rc) {
            header++;
            assert_int_equal(rc, REC_ECORRUPT);
        } else if (at < len - 12) { /* the trailer's bytes only cost the closed flag */
            chunks++;
            assert_int_equal(info.damaged, 1);
            size_t off;
            int k;
            damage_place(info.damage, &off, &k);
            assert_in_range(off, 0, at);
            /* Cut at the damaged chunk, the file is intact and has exactly K chunks. */
            rec_reader *rd = NULL;
            assert_int_equal(rec_reader_open_mem(&rd, b, off, "cut.rec", NULL, err, sizeof err), 0);
            assert_int_equal(rec_reader_info(rd)->damaged, 0);
            assert_int_equal(rec_reader_info(rd)->n_chunks, k);
            assert_int_equal(rec_reader_info(rd)->last_step, info.last_step);
            rec_reader_close(rd);
        }
        b[at] ^= 0x10;
    }
    printf("flipped bytes: %d in the header (refused), %d in chunks (damaged)\n", header, chunks);
    assert_in_range(header, 1, 1000);
    assert_in_range(chunks, 10, 1000);
    free(b);
    run_free(&r);
}

static void test_a_wrong_format_version_is_refused_with_its_offset(void **state)
{
    (void)state;
    run r;
    char path[256], err[512];
    small_recording("version", path, sizeof path, &r);
    size_t len;
    uint8_t *b = read_all(path, &len);
    b[8] = 7;
    rec_reader *rd = NULL;
    assert_int_equal(rec_reader_open_mem(&rd, b, len, "v7.rec", NULL, err, sizeof err),
                     REC_EVERSION);
    assert_null(rd);
    assert_string_equal(err, "v7.rec: offset 8: format version 7, this build reads 2");
    /* Not a recording at all. */
    assert_int_equal(rec_reader_open_mem(&rd, (const uint8_t *)"{\"name\": 1}", 11, "x.json", NULL,
                                         err, sizeof err),
                     REC_EFORMAT);
    assert_contains(err, "x.json: offset 0: not a recording");
    assert_int_equal(rec_reader_open_mem(&rd, b, 0, "empty.rec", NULL, err, sizeof err),
                     REC_EFORMAT);
    free(b);
    run_free(&r);
}

static void test_an_unclosed_file_is_read_by_scanning(void **state)
{
    (void)state;
    run r;
    run_defaults(&r);
    r.steps = 3000;
    r.leave_open = 1;
    char path[256], copy[256];
    new_path(path, sizeof path, "unclosed");
    new_path(copy, sizeof copy, "unclosed-copy");
    record_run(path, &r);
    /* What a kill -9 leaves: everything flushed, no index, no trailer. */
    size_t len;
    uint8_t *b = read_all(path, &len);
    assert_int_equal(len, r.bytes);
    write_all(copy, b, len);
    assert_int_equal(rec_writer_close(r.open_writer, (uint64_t)r.n), 0);
    rec_reader *rd = open_ok(copy);
    const rec_info *info = rec_reader_info(rd);
    assert_int_equal(info->closed, 0);
    assert_int_equal(info->damaged, 0);
    assert_int_equal(info->last_step, (uint64_t)r.n);
    assert_int_equal(info->n_events, r.n_events);
    rec_player *p = player_ok(rd);
    play_to_end(p, &r);
    assert_int_equal(rec_player_divergences(p), 0);
    rec_player_destroy(p);
    rec_reader_close(rd);
    rd = open_ok(path);
    assert_int_equal(rec_reader_info(rd)->closed, 1);
    assert_in_range(rec_reader_info(rd)->file_bytes, len + 12, len + 1000); /* index, trailer */
    rec_reader_close(rd);
    free(b);
    run_free(&r);
}

/* An independent CRC-32 (bit by bit), to forge a header the way a hostile file would. */
static uint32_t crc32_bits(const uint8_t *p, size_t n)
{
    uint32_t c = 0xffffffffu;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int k = 0; k < 8; k++)
            c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return ~c;
}

static void put32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

static uint8_t *put_varint(uint8_t *p, uint64_t v)
{
    for (; v >= 0x80; v >>= 7)
        *p++ = (uint8_t)(v | 0x80);
    *p++ = (uint8_t)v;
    return p;
}

static uint64_t get_varint(const uint8_t *b, size_t *at)
{
    uint64_t v = 0;
    for (int s = 0;; s += 7) {
        uint8_t c = b[(*at)++];
        v |= (uint64_t)(c & 0x7f) << s;
        if (!(c & 0x80))
            return v;
    }
}

/* The recording as a build whose world_state is 8 bytes longer would have written it,
 * rebuilt by following docs/recording.md: the header's state_size changed (and its CRC),
 * every keyframe chunk replaced by a raw one with the inputs in effect and a state of the
 * other size, the data chunks copied as they are (they do not depend on the layout), the
 * index and trailer left off (their offsets would be wrong). */
static uint8_t *forge_other_layout(const uint8_t *b, size_t len, const run *r, size_t *out_len)
{
    const size_t ss = sizeof(world_state) + 8;
    uint32_t hlen =
        (uint32_t)b[12] | (uint32_t)b[13] << 8 | (uint32_t)b[14] << 16 | (uint32_t)b[15] << 24;
    size_t hdr_end = 16 + (size_t)hlen + 4;
    uint8_t *o = malloc(len * 4 + 100000);
    assert_non_null(o);
    memcpy(o, b, hdr_end);
    put32(o + 20, (uint32_t)ss);
    put32(o + 16 + hlen, crc32_bits(o, 16 + (size_t)hlen));
    size_t n = hdr_end, at = hdr_end;
    uint64_t prev_end = 0;
    while (at < len) {
        size_t c0 = at;
        uint8_t b0 = b[at++];
        size_t stored = (size_t)get_varint(b, &at);
        if (b0 & 0x04)
            get_varint(b, &at);
        uint64_t gap = (b0 & 0x08) ? get_varint(b, &at) : 0;
        uint64_t span = get_varint(b, &at);
        size_t total = at - c0 + stored + 4;
        uint64_t start = prev_end + gap;
        prev_end = start + span;
        if ((b0 & 3) == 3)
            break;
        if ((b0 & 3) != 2) {
            memcpy(o + n, b + c0, total);
            n += total;
            at = c0 + total;
            continue;
        }
        /* payload: flags 0, the cranes' inputs in the wide form, the state */
        uint8_t pl[512], *p = pl;
        world_inputs in;
        memset(&in, 0, sizeof in);
        if (start > r->start_tick)
            in = r->inputs[start - r->start_tick - 1];
        *p++ = 0;
        *p++ = 1;
        unsigned mask = 0;
        for (int a = 0; a < SIM_MAX_AXES; a++)
            if (in.crane[0].lever[a] != 0 || signbit(in.crane[0].lever[a]))
                mask |= 1u << a;
        *p++ = (uint8_t)mask;
        for (int a = 0; a < SIM_MAX_AXES; a++) {
            if (!(mask & (1u << a)))
                continue;
            double v = in.crane[0].lever[a];
            long k = lround(v * 32767.0);
            if ((double)k / 32767.0 == v && !(v == 0 && signbit(v))) {
                *p++ = (uint8_t)k;
                *p++ = (uint8_t)((uint16_t)k >> 8);
            } else {
                *p++ = 0x00;
                *p++ = 0x80;
                memcpy(p, &v, 8); /* little-endian host */
                p += 8;
            }
        }
        p = put_varint(p, in.crane[0].switches);
        size_t in_len = (size_t)(p - pl);
        uint8_t *q = o + n;
        *q++ = (uint8_t)(0xa2 | (gap ? 0x08 : 0));
        q = put_varint(q, in_len + ss);
        if (gap)
            q = put_varint(q, gap);
        q = put_varint(q, 0);
        memcpy(q, pl, in_len);
        q += in_len;
        memset(q, 0x5a, ss);
        q += ss;
        put32(q, crc32_bits(o + n, (size_t)(q - (o + n))));
        q += 4;
        n = (size_t)(q - o);
        at = c0 + total;
    }
    *out_len = n;
    return o;
}

static void test_another_builds_state_layout_replays_from_tick_0_or_is_refused(void **state)
{
    (void)state;
    char path[256], err[512];
    for (int late = 0; late < 2; late++) {
        run q;
        run_defaults(&q);
        q.steps = 2000;
        q.hash_steps = 100;
        q.keyframe_steps = 600;
        q.wind_step = 700;
        q.start_tick = late ? 500 : 0;
        new_path(path, sizeof path, late ? "layout-late" : "layout-0");
        record_run(path, &q);
        size_t len, flen;
        uint8_t *b = read_all(path, &len);
        uint8_t *f = forge_other_layout(b, len, &q, &flen);
        rec_reader *rd = NULL;
        assert_int_equal(rec_reader_open_mem(&rd, f, flen, "other.rec", NULL, err, sizeof err), 0);
        const rec_info *info = rec_reader_info(rd);
        assert_int_equal(info->damaged, 0);
        assert_int_equal(info->closed, 0);
        assert_int_equal(info->n_keyframes, late ? 1 + 4 : 1 + 3); /* at 600, 1200, ... */
        assert_int_equal(rec_reader_header(rd)->state_size, sizeof(world_state) + 8);
        rec_player *p = NULL;
        int rc = rec_player_create(&p, rd, err, sizeof err);
        if (late) {
            /* Starting at step 500, there is no initial state to start from. */
            assert_int_equal(rc, REC_ESTATE);
            assert_null(p);
            assert_contains(err, "other.rec: the keyframes hold another build's");
        } else {
            /* From tick 0 the scenario's initial state is the start: replayed without the
             * keyframes, and seeks go by the player's own marks. */
            assert_int_equal(rc, 0);
            play_to_end(p, &q);
            assert_int_equal(rec_player_divergences(p), 0);
            const uint64_t ts[] = {1500, 10, 1999, 650, 0, 2000};
            for (size_t i = 0; i < sizeof ts / sizeof ts[0]; i++) {
                assert_int_equal(rec_player_seek(p, ts[i]), 0);
                assert_int_equal(world_hash(rec_player_world(p)), q.hash[ts[i]]);
            }
            rec_player_destroy(p);
        }
        rec_reader_close(rd);
        /* Only the header claiming the other size: the keyframes then do not fit it, and
         * the first one is the damage. */
        uint32_t hlen = (uint32_t)b[12] | (uint32_t)b[13] << 8;
        put32(b + 20, (uint32_t)sizeof(world_state) + 8);
        put32(b + 16 + hlen, crc32_bits(b, 16 + (size_t)hlen));
        assert_int_equal(rec_reader_open_mem(&rd, b, len, "bad.rec", NULL, err, sizeof err), 0);
        assert_int_equal(rec_reader_info(rd)->damaged, 1);
        assert_int_equal(rec_reader_info(rd)->n_keyframes, 0);
        assert_int_equal(rec_player_create(&p, rd, err, sizeof err), REC_ECORRUPT);
        rec_reader_close(rd);
        free(f);
        free(b);
        run_free(&q);
    }
}

/* ------------------------------------------------------------------------------------------
 * Write errors
 */

static void test_a_writer_under_a_missing_directory_says_why(void **state)
{
    (void)state;
    char path[256], err[512];
    snprintf(path, sizeof path, "%s/no-such-dir/a.rec", fx.dir);
    world *w = world_create(fx.s);
    rec_header h = s0_header(0, 0);
    rec_writer *wr = (rec_writer *)&h; /* must be set to NULL */
    assert_int_equal(rec_writer_open(&wr, path, &h, w, NULL, err, sizeof err), REC_EIO);
    assert_null(wr);
    assert_contains(err, path);
    assert_contains(err, strerror(ENOENT));
    /* An existing file is never overwritten. */
    new_path(path, sizeof path, "exists");
    write_all(path, (const uint8_t *)"keep", 4);
    assert_int_equal(rec_writer_open(&wr, path, &h, w, NULL, err, sizeof err), REC_EIO);
    assert_contains(err, strerror(EEXIST));
    size_t len;
    uint8_t *b = read_all(path, &len);
    assert_int_equal(len, 4);
    free(b);
    world_destroy(w);
}

/* In a child with a 64 kB file size limit (and SIGXFSZ ignored, so write() fails with
 * EFBIG instead of killing it): the writer must stop with a sticky error and a message. */
static int child_write_until_the_limit(const char *path)
{
    struct rlimit rl = {.rlim_cur = 64 << 10, .rlim_max = 64 << 10};
    signal(SIGXFSZ, SIG_IGN);
    if (setrlimit(RLIMIT_FSIZE, &rl) != 0)
        return 10;
    char err[512];
    world *w = world_create(fx.s);
    rec_header h = s0_header(20, 60); /* a keyframe every half second fills 64 kB fast */
    rec_writer *wr = NULL;
    if (rec_writer_open(&wr, path, &h, w, NULL, err, sizeof err) != 0)
        return 11;
    world_inputs in;
    memset(&in, 0, sizeof in);
    int failed_at = -1;
    for (int i = 0; i < 100000 && failed_at < 0; i++) {
        in.crane[0].lever[0] = (i / 60) % 2 ? 0.5 : -0.25;
        rec_writer_inputs(wr, world_get_state(w)->tick, &in);
        world_step(w, &in, fx.s->dt);
        rec_writer_after_step(wr, w);
        if (i % 60 == 59 && rec_writer_flush(wr) != 0)
            failed_at = i;
    }
    if (failed_at < 0)
        return 12;
    if (rec_writer_error(wr, err, sizeof err) != REC_EIO)
        return 13;
    if (!strstr(err, path) || !strstr(err, "write at offset ") || !strstr(err, strerror(EFBIG)))
        return 14;
    uint64_t bytes = rec_writer_bytes(wr);
    if (bytes > (64u << 10))
        return 15;
    /* Later calls are no-ops. */
    rec_writer_inputs(wr, world_get_state(w)->tick, &in);
    rec_writer_after_step(wr, w);
    rec_writer_event(wr, &(rec_event){.tick = 1});
    if (rec_writer_flush(wr) != REC_EIO || rec_writer_bytes(wr) != bytes)
        return 16;
    if (rec_writer_close(wr, 0) != REC_EIO)
        return 17;
    world_destroy(w);
    printf("write error at step %d after %" PRIu64 " bytes: %s\n", failed_at, bytes, err);
    fflush(stdout);
    return 0;
}

static void test_a_write_error_mid_recording_is_sticky_and_keeps_what_was_written(void **state)
{
    (void)state;
    char path[256], err[512];
    new_path(path, sizeof path, "fsize");
    fflush(stdout);
    pid_t pid = fork();
    assert_int_ge(pid, 0);
    if (pid == 0)
        _exit(child_write_until_the_limit(path));
    int status = 0;
    assert_int_equal(waitpid(pid, &status, 0), pid);
    if (!WIFEXITED(status))
        fail_msg("the writing child did not exit (wait status 0x%x, signal %d)", status,
                 WIFSIGNALED(status) ? WTERMSIG(status) : 0);
    assert_int_equal(WEXITSTATUS(status), 0);
    /* What reached the disk opens and replays. */
    rec_reader *rd = NULL;
    assert_int_equal(rec_reader_open(&rd, path, NULL, err, sizeof err), 0);
    const rec_info *info = rec_reader_info(rd);
    assert_int_equal(info->closed, 0);
    assert_in_range(info->last_step, 60, 100000);
    rec_player *p = player_ok(rd);
    rec_step_result res;
    while (rec_player_advance(p, &res) == 0)
        ;
    assert_int_equal(rec_player_step_now(p), info->last_step);
    assert_int_equal(rec_player_divergences(p), 0);
    assert_in_range(info->n_hashes, 3, 100000);
    rec_player_destroy(p);
    rec_reader_close(rd);
}

/* The writer logs each step's inputs and encodes them later (at a flush, a hash, an event,
 * or when its log fills): four cranes whose levers change at some steps and not at others,
 * the last cranes going back to neutral (shorter log entries) and out again, raw doubles
 * and -0.0, events between the inputs (one stamped 5 steps late), and 1,500 steps with one
 * flush in the middle, so the log fills many times. Every step replays with exactly the
 * inputs it was given, and the world with the original's hash. */
static void test_logged_inputs_of_four_cranes_replay_step_by_step(void **state)
{
    (void)state;
    enum { N = 1500 };
    char path[256], err[512];
    new_path(path, sizeof path, "log");
    world *w = world_create(fx.s);
    assert_non_null(w);
    rec_header h = s0_header(50, 600);
    rec_writer *wr = NULL;
    assert_int_equal(rec_writer_open(&wr, path, &h, w, NULL, err, sizeof err), 0);
    world_inputs *fed = calloc(N, sizeof *fed);
    uint64_t *hash = calloc(N + 1, sizeof *hash);
    assert_non_null(fed);
    assert_non_null(hash);
    world_inputs in;
    memset(&in, 0, sizeof in);
    int n_events = 0;
    for (int i = 0; i < N; i++) {
        const uint64_t step = world_get_state(w)->tick;
        for (int c = 0; c < SIM_MAX_CRANES; c++) {
            int neutral = (c == 3 && i >= 400 && i < 700) || (c >= 2 && i >= 450 && i < 650);
            for (int a = 0; a < 3; a++) {
                double v = i % (2 + c + a) == 0
                               ? (double)((i * 37 + c * 11 + a) % 20001 - 10000) / 32767.0
                               : in.crane[c].lever[a];
                if (c == 1 && a == 2 && i % 97 == 0)
                    v = 0.25 * sin(0.01 * i); /* not a multiple of 1/32767 */
                if (c == 2 && a == 0 && i % 89 == 0)
                    v = -0.0;
                in.crane[c].lever[a] = neutral ? 0.0 : v;
            }
            in.crane[c].switches = neutral ? 0u : (uint32_t)((i / 60 + c) % 4);
        }
        fed[i] = in;
        hash[i] = world_hash(w);
        rec_writer_inputs(wr, step, &in);
        if (i % 37 == 1) /* (an event at tick 0 is before the first step a player makes) */
            rec_writer_event(wr, &(rec_event){.tick = step,
                                              .seq = (uint32_t)++n_events,
                                              .type = 32,
                                              .a = "ground",
                                              .b = "HOIST"});
        if (i % 111 == 0 && step >= 5)
            rec_writer_event(
                wr, &(rec_event){
                        .tick = step - 5, .seq = (uint32_t)++n_events, .type = 40, .a = "late"});
        world_step(w, &in, fx.s->dt);
        rec_writer_after_step(wr, w);
        if (i == N / 2)
            assert_int_equal(rec_writer_flush(wr), 0);
    }
    hash[N] = world_hash(w);
    assert_int_equal(rec_writer_close(wr, N), 0);
    world_destroy(w);

    rec_reader *rd = open_ok(path);
    const rec_info *info = rec_reader_info(rd);
    assert_int_equal(info->closed, 1);
    assert_int_equal(info->n_events, n_events);
    assert_int_equal(info->n_hashes, N / 50);
    rec_player *p = player_ok(rd);
    rec_step_result res;
    int events = 0;
    for (int i = 0; i < N; i++) {
        assert_int_equal(world_hash(rec_player_world(p)), hash[i]);
        assert_int_equal(rec_player_advance(p, &res), 0);
        for (int c = 0; c < SIM_MAX_CRANES; c++) {
            const crane_input *got = &rec_player_inputs(p)->crane[c], *want = &fed[i].crane[c];
            for (int a = 0; a < SIM_MAX_AXES; a++)
                if (memcmp(&got->lever[a], &want->lever[a], sizeof got->lever[a]) != 0)
                    fail_msg("step %d, crane %d, lever %d: %a, fed %a", i, c, a, got->lever[a],
                             want->lever[a]);
            assert_int_equal(got->switches, want->switches);
        }
        assert_int_equal(res.diverged, 0);
        events += res.n_events;
    }
    assert_int_equal(world_hash(rec_player_world(p)), hash[N]);
    assert_int_equal(rec_player_divergences(p), 0);
    assert_int_equal(events, n_events);
    rec_player_destroy(p);
    rec_reader_close(rd);
    free(fed);
    free(hash);
}

/* The heap's in-use bytes do not move while a writer records: no allocation after open
 * (zstd's workspace included). Under ASan mallinfo2() reports nothing, which passes. */
static void test_the_writer_allocates_nothing_after_open(void **state)
{
    (void)state;
    char path[256], err[256];
    new_path(path, sizeof path, "noalloc");
    world *w = world_create(fx.s);
    rec_header h = s0_header(30, 90);
    rec_writer *wr = NULL;
    assert_int_equal(rec_writer_open(&wr, path, &h, w, NULL, err, sizeof err), 0);
    world_inputs in;
    memset(&in, 0, sizeof in);
    size_t before = mallinfo2().uordblks;
    for (int i = 0; i < 3000; i++) {
        uint64_t step = world_get_state(w)->tick;
        in.crane[0].lever[0] = sin(i * 0.01);
        in.crane[0].lever[1] = (double)(i % 300) / 32767.0;
        rec_writer_inputs(wr, step, &in);
        if (i % 500 == 0) {
            rec_op op = {.kind = REC_OP_CHART, .crane = 0, .chart = 0};
            rec_writer_op(wr, step, &op);
            rec_writer_event(wr, &(rec_event){.tick = step, .seq = (uint32_t)i, .a = "x"});
        }
        world_step(w, &in, fx.s->dt);
        rec_writer_after_step(wr, w);
        if (i % 120 == 119)
            assert_int_equal(rec_writer_flush(wr), 0);
    }
    size_t after = mallinfo2().uordblks;
    assert_int_equal(after, before);
    assert_int_equal(rec_writer_close(wr, world_get_state(w)->tick), 0);
    world_destroy(w);
}

static void test_records_out_of_step_order_stop_the_writer(void **state)
{
    (void)state;
    char path[256], err[512];
    new_path(path, sizeof path, "order");
    world *w = world_create(fx.s);
    rec_header h = s0_header(0, 0);
    rec_writer *wr = NULL;
    assert_int_equal(rec_writer_open(&wr, path, &h, w, NULL, err, sizeof err), 0);
    world_inputs in;
    memset(&in, 0, sizeof in);
    for (int i = 0; i < 10; i++) {
        in.crane[0].lever[0] = i == 5 ? 0.5 : 0;
        rec_writer_inputs(wr, world_get_state(w)->tick, &in);
        world_step(w, &in, fx.s->dt);
        rec_writer_after_step(wr, w);
    }
    assert_int_equal(rec_writer_flush(wr), 0);
    in.crane[0].lever[0] = 1;
    rec_writer_inputs(wr, 3, &in); /* step 3 after steps up to 10 were written */
    assert_int_equal(rec_writer_error(wr, err, sizeof err), REC_EINVAL);
    assert_contains(err, "step 3 is before step 10");
    assert_int_equal(rec_writer_close(wr, 10), REC_EINVAL);
    world_destroy(w);
    assert_string_equal(rec_strerror(REC_ESTATE), "keyframes of another build's state layout");
    assert_string_equal(rec_strerror(12345), "unknown error");
}

/* docs/recording.md's worked example, a data chunk of 16 bytes, appended to a file that
 * holds only a header and its first keyframe at tick 0: the hoist lever (axis 2) goes to
 * -1 at step 5 (the wide form, k = -32767) and 10/32767 up from there at step 65 (a
 * one-byte step), and the chunk reaches step 120. */
static void test_the_worked_example_of_the_format_document_decodes(void **state)
{
    (void)state;
    static const uint8_t chunk[16] = {0xa1, 0x09, 0x78, 0x40, 0x05, 0x04, 0x01, 0x80,
                                      0x00, 0x3c, 0x04, 0x14, 0x3b, 0x82, 0x15, 0x4d};
    char path[256], err[256];
    new_path(path, sizeof path, "example");
    world *w = world_create(fx.s);
    rec_header h = s0_header(0, 0);
    rec_writer *wr = NULL;
    assert_int_equal(rec_writer_open(&wr, path, &h, w, NULL, err, sizeof err), 0);
    size_t len;
    uint8_t *b = read_all(path, &len);
    assert_int_equal(rec_writer_close(wr, 0), 0);
    world_destroy(w);
    uint8_t *f = malloc(len + sizeof chunk);
    assert_non_null(f);
    memcpy(f, b, len);
    memcpy(f + len, chunk, sizeof chunk);
    rec_reader *rd = NULL;
    assert_int_equal(
        rec_reader_open_mem(&rd, f, len + sizeof chunk, "example.rec", NULL, err, sizeof err), 0);
    const rec_info *info = rec_reader_info(rd);
    assert_int_equal(info->damaged, 0);
    assert_int_equal(info->n_chunks, 2);
    assert_int_equal(info->n_inputs, 2);
    assert_int_equal(info->last_step, 120);
    rec_player *p = player_ok(rd);
    assert_int_equal(rec_player_seek(p, 6), 0);
    assert_dbl_eq(rec_player_inputs(p)->crane[0].lever[2], -1.0);
    assert_int_equal(rec_player_seek(p, 66), 0);
    assert_dbl_eq(rec_player_inputs(p)->crane[0].lever[2], -32757.0 / 32767.0);
    assert_int_equal(rec_player_seek(p, 120), 0);
    rec_player_destroy(p);
    rec_reader_close(rd);
    free(f);
    free(b);
}

/* ------------------------------------------------------------------------------------------
 * Fuzz seeds
 */

/* Small recordings of every kind, each checked here; with REC_FUZZ_CORPUS=DIR in the
 * environment they are also written there (how tests/fuzz/corpus/record/ was made). */
static void test_the_fuzz_seeds_open_as_their_kind_says(void **state)
{
    (void)state;
    const char *out = getenv("REC_FUZZ_CORPUS");
    struct {
        const char *name;
        int steps, levers, hash_steps, keyframe_steps, wind, reset, leave_open, cut, signals;
    } seeds[] = {
        {"closed-2s", 240, LEVERS_SCRIPT, 0, 0, -1, -1, 0, 0, 0},
        {"signals", 360, LEVERS_WIRE, 60, 180, 30, 200, 0, 0, 25},
        {"dense-wire", 480, LEVERS_WIRE, 20, 60, 100, 300, 0, 0, 0},
        {"gamepad-1s", 120, LEVERS_GAMEPAD, 30, 90, 50, -1, 0, 0, 0},
        {"unclosed", 360, LEVERS_WIRE, 40, 120, 10, -1, 1, 0, 0},
        {"truncated", 480, LEVERS_WIRE, 20, 60, 100, 300, 0, 1, 0},
    };
    for (size_t i = 0; i < sizeof seeds / sizeof seeds[0]; i++) {
        run r;
        run_defaults(&r);
        r.steps = seeds[i].steps;
        r.levers = seeds[i].levers;
        r.hash_steps = (uint32_t)seeds[i].hash_steps;
        r.keyframe_steps = (uint32_t)seeds[i].keyframe_steps;
        r.wind_step = seeds[i].wind;
        r.reset_step = seeds[i].reset;
        r.leave_open = seeds[i].leave_open;
        r.signal_every = seeds[i].signals;
        r.flush_every = 60;
        char path[256];
        new_path(path, sizeof path, seeds[i].name);
        record_run(path, &r);
        size_t len;
        uint8_t *b = read_all(path, &len);
        if (r.open_writer)
            rec_writer_close(r.open_writer, (uint64_t)r.n);
        if (seeds[i].cut)
            len = len * 2 / 3;
        assert_in_range(len, 2000, 16384); /* the fuzz run's -max_len */
        rec_reader *rd = NULL;
        char err[256];
        assert_int_equal(rec_reader_open_mem(&rd, b, len, seeds[i].name, NULL, err, sizeof err), 0);
        assert_int_equal(rec_reader_info(rd)->closed, !seeds[i].leave_open && !seeds[i].cut);
        assert_int_equal(rec_reader_info(rd)->damaged, seeds[i].cut);
        rec_reader_close(rd);
        printf("seed %-10s %5zu bytes\n", seeds[i].name, len);
        if (out) {
            char o[512];
            snprintf(o, sizeof o, "%s/%s.rec", out, seeds[i].name);
            write_all(o, b, len);
        }
        free(b);
        run_free(&r);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_a_recorded_lift_with_wind_and_a_reset_replays_bit_identically),
        cmocka_unit_test(test_many_keyframes_and_hashes_replay_bit_identically),
        cmocka_unit_test(test_the_recording_of_the_s0_script_is_small),
        cmocka_unit_test(test_an_unrecorded_change_shows_as_a_divergence),
        cmocka_unit_test(test_the_header_comes_back_as_written),
        cmocka_unit_test(test_seek_then_play_equals_playing_from_the_start),
        cmocka_unit_test(test_gamepad_levers_and_raw_doubles_replay_exactly),
        cmocka_unit_test(test_chunks_that_do_not_compress_skip_the_data_stream),
        cmocka_unit_test(test_events_come_back_with_their_ticks_texts_and_numbers),
        cmocka_unit_test(test_a_file_truncated_anywhere_keeps_its_intact_prefix),
        cmocka_unit_test(test_a_flipped_byte_ends_the_recording_at_its_chunk),
        cmocka_unit_test(test_a_wrong_format_version_is_refused_with_its_offset),
        cmocka_unit_test(test_an_unclosed_file_is_read_by_scanning),
        cmocka_unit_test(test_another_builds_state_layout_replays_from_tick_0_or_is_refused),
        cmocka_unit_test(test_a_writer_under_a_missing_directory_says_why),
        cmocka_unit_test(test_a_write_error_mid_recording_is_sticky_and_keeps_what_was_written),
        cmocka_unit_test(test_logged_inputs_of_four_cranes_replay_step_by_step),
        cmocka_unit_test(test_the_writer_allocates_nothing_after_open),
        cmocka_unit_test(test_records_out_of_step_order_stop_the_writer),
        cmocka_unit_test(test_the_worked_example_of_the_format_document_decodes),
        cmocka_unit_test(test_the_fuzz_seeds_open_as_their_kind_says),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
