/*
 * test_session_pause.c: a paused session keeps its crew. While paused the server's tick
 * stands still, so every snapshot it sends repeats the newest tick: a keep-alive every
 * 250 ms, and at once when the state changes in place (the pause flag itself, a wind set
 * while paused). The client core must take those as signs of life (no "no snapshot for
 * 5 s" timeout), apply the state that changed (every view says paused), and acknowledge.
 *
 * The real crane-server runs the quick lift. The operator and the instructor are in-process
 * cl_clients (their state can be read); a signal person and an observer are crane-client
 * --headless processes. The instructor pauses for 30 s (longer than the 5 s snapshot
 * timeout, several times over), sets the wind while paused, and resumes. The assertions are
 * on what the code decided (states, flags, ticks, counters, the CSV's render times); the
 * waits are generous, and no elapsed time is bounded from above.
 */
#include "client.h"
#include "harness.h"

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SCENARIO CRANE_SOURCE_DIR "/tests/integration/data/quick-lift.json"
#define PAUSE_S 30.0
#define WAIT_S 15.0 /* generous: what a loaded machine may need for one step */
#define MAX_EV 512

enum { OP, INS, N_CL };
enum { SIG, OBS, N_BOT };
static const char *const cl_names[N_CL] = {"operator", "instructor"};
static const char *const bot_names[N_BOT] = {"ground", "observer"};

typedef struct {
    it_fixture it; /* the folder and the server */
    cl_client *cl[N_CL];
    double last_rt[N_CL]; /* the render time must never go back */
    pid_t bot[N_BOT];
} fixture;

static int setup(void **state)
{
    fixture *f = it_fixture_create(sizeof *f, "pause", SCENARIO);
    if (!f)
        return -1;
    for (int i = 0; i < N_CL; i++)
        f->last_rt[i] = -INFINITY;
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    fixture *f = *state;
    if (f) {
        for (int i = 0; i < N_CL; i++)
            cl_client_destroy(f->cl[i]);
        it_fixture_destroy(f);
    }
    return 0;
}

/* Services every in-process client once (a few ms each), checks that none has left the
 * session (or failed to join) and that no render time went back. */
static void service_all(fixture *f)
{
    for (int i = 0; i < N_CL; i++) {
        assert_int_equal(cl_client_service(f->cl[i], 2), 0);
        if (cl_client_state(f->cl[i]) == CL_STATE_CONNECTING)
            continue;
        if (cl_client_state(f->cl[i]) != CL_STATE_JOINED)
            fprintf(stderr, "%s: %s (%s)\n", cl_names[i], cl_state_name(cl_client_state(f->cl[i])),
                    cl_client_reason(f->cl[i]));
        assert_int_equal(cl_client_state(f->cl[i]), CL_STATE_JOINED);
        proto_view v;
        double rt = 0;
        if (cl_client_view(f->cl[i], &v, &rt) == 0) {
            assert_ge(rt, f->last_rt[i]);
            f->last_rt[i] = rt;
        }
    }
}

/* Services until pred(f) holds (returns 1) or timeout_s passes (0). */
static int service_until(fixture *f, double timeout_s, int (*pred)(fixture *));
/* service_until() as an assert: when pred does not hold in time, prints what each
 * in-process client has (state, newest tick, paused) and fails naming the predicate. */
#define assert_serviced_until(f, timeout_s, pred) service_until_or_fail(f, timeout_s, pred, #pred)
static void service_until_or_fail(fixture *f, double timeout_s, int (*pred)(fixture *),
                                  const char *what)
{
    if (service_until(f, timeout_s, pred))
        return;
    for (int i = 0; i < N_CL; i++) {
        const proto_state *st = f->cl[i] ? cl_client_latest(f->cl[i]) : NULL;
        print_error("%s: %s, newest tick %ld%s\n", cl_names[i],
                    f->cl[i] ? cl_state_name(cl_client_state(f->cl[i])) : "not created",
                    st ? (long)st->tick : -1L, st && st->paused ? " (paused)" : "");
    }
    fail_msg("%s did not hold within %.0f s", what, timeout_s);
}

static int service_until(fixture *f, double timeout_s, int (*pred)(fixture *))
{
    double deadline = it_now() + timeout_s;
    for (;;) {
        service_all(f);
        if (pred(f))
            return 1;
        if (it_now() > deadline)
            return 0;
    }
}

static int clients_joined(fixture *f)
{
    for (int i = 0; i < N_CL; i++)
        if (!f->cl[i] || cl_client_state(f->cl[i]) != CL_STATE_JOINED ||
            !cl_client_latest(f->cl[i]))
            return 0;
    return 1;
}

static int bots_joined(fixture *f)
{
    char path[512];
    for (int b = 0; b < N_BOT; b++) {
        it_client_file(path, sizeof path, f->it.dir, bot_names[b], "err");
        char *t = it_read_file(path, NULL);
        int ok = t && strstr(t, "joined session");
        free(t);
        if (!ok)
            return 0;
    }
    return 1;
}

static int roster_of_four(fixture *f)
{
    return cl_client_roster(f->cl[INS], NULL)->n == 4;
}

/* 1 when client i's newest state and its rendered view both say paused (want 1) or both
 * say running (want 0). */
static int view_says(fixture *f, int i, int want)
{
    proto_view v;
    const proto_state *st = cl_client_latest(f->cl[i]);
    return st && st->paused == want && cl_client_view(f->cl[i], &v, NULL) == 0 && v.paused == want;
}

static int all_paused(fixture *f)
{
    return view_says(f, OP, 1) && view_says(f, INS, 1);
}

static uint32_t paused_tick;

static int all_running_past_pause(fixture *f)
{
    for (int i = 0; i < N_CL; i++)
        if (!view_says(f, i, 0) || cl_client_latest(f->cl[i])->tick <= paused_tick)
            return 0;
    return 1;
}

static int wind_arrived(fixture *f)
{
    for (int i = 0; i < N_CL; i++) {
        proto_view v;
        if (cl_client_latest(f->cl[i])->wind_dmps != 70 ||
            cl_client_view(f->cl[i], &v, NULL) != 0 || fabs(v.wind_mps - 7.0) > 1e-9)
            return 0;
    }
    return 1;
}

/* Running for a while is measured in server time, the ticks: every client has seen
 * run_to_tick (instead of servicing for so many seconds of a clock that a loaded machine
 * stretches). */
static uint32_t run_to_tick;

static int all_reached_run_to_tick(fixture *f)
{
    for (int i = 0; i < N_CL; i++)
        if (cl_client_latest(f->cl[i])->tick < run_to_tick)
            return 0;
    return 1;
}

/* run_to_tick = s seconds of server time after the operator's newest tick. */
static void run_for(fixture *f, double s)
{
    uint32_t now = cl_client_latest(f->cl[OP])->tick;
    run_to_tick = now + (uint32_t)lround(s / cl_client_welcome(f->cl[OP])->dt);
    assert_serviced_until(f, WAIT_S + s, all_reached_run_to_tick);
}

static void instruct(fixture *f, int cmd, double wind)
{
    msg_instructor m;
    memset(&m, 0, sizeof m);
    m.cmd = (uint8_t)cmd;
    m.crane = -1;
    m.wind[0] = (float)wind;
    m.wind[1] = 1.0f;
    assert_int_equal(cl_client_send_instructor(f->cl[INS], &m), 0);
}

static void bots_alive(const fixture *f)
{
    char path[512];
    for (int b = 0; b < N_BOT; b++) {
        it_client_file(path, sizeof path, f->it.dir, bot_names[b], "err");
        it_assert_alive(f->bot[b], bot_names[b], path);
    }
}

/* A hand signal every second of script time, so a script clock that ran on during the
 * pause would show as signals stamped with the paused tick. */
static void write_signal_script(const fixture *f, char *path, size_t n)
{
    snprintf(path, n, "%s/signals-every-second.script", f->it.dir);
    FILE *s = fopen(path, "w");
    assert_non_null(s);
    for (int t = 1; t <= 80; t++)
        fprintf(s, "%d signal %s\n", t, t % 2 ? "HOIST" : "STOP");
    fprintf(s, "100 end\n");
    assert_int_equal(fclose(s), 0);
}

static void a_paused_session_keeps_its_crew_and_shows_paused_to_everyone(void **state)
{
    fixture *f = *state;
    const char *codes[N_CL] = {it_server_code(&f->it.srv, "operator", "TC1"),
                               it_server_code(&f->it.srv, "instructor", NULL)};
    const char *bot_codes[N_BOT] = {it_server_code(&f->it.srv, "signal", NULL),
                                    it_server_code(&f->it.srv, "observer", NULL)};
    for (int i = 0; i < N_CL; i++) {
        assert_non_null(codes[i]);
        char e[256];
        cl_config cfg = {
            .host = "127.0.0.1", .port = f->it.srv.port, .code = codes[i], .name = cl_names[i]};
        assert_int_equal(cl_client_create(&cfg, &f->cl[i], e, sizeof e), 0);
    }
    assert_serviced_until(f, WAIT_S, clients_joined);

    char script_path[512];
    write_signal_script(f, script_path, sizeof script_path);
    const char *const sig_args[] = {"--duration", "300",       "--rate", "10",
                                    "--script",   script_path, NULL};
    const char *const obs_args[] = {"--duration", "300", "--rate", "10", NULL};
    for (int b = 0; b < N_BOT; b++) {
        assert_non_null(bot_codes[b]);
        f->bot[b] = it_client_start(&f->it.ps, f->it.srv.port, bot_codes[b], bot_names[b],
                                    f->it.dir, b == SIG ? sig_args : obs_args);
        assert_int_gt(f->bot[b], 0);
    }
    assert_serviced_until(f, WAIT_S, bots_joined);
    assert_serviced_until(f, WAIT_S, roster_of_four);

    /* Running: the operator slews, the ticks advance. */
    crane_input in;
    memset(&in, 0, sizeof in);
    in.lever[0] = 0.5;
    assert_int_equal(cl_client_set_input(f->cl[OP], &in), 0);
    uint32_t t_run = cl_client_latest(f->cl[OP])->tick;
    run_for(f, 1.0);
    assert_in_range(cl_client_latest(f->cl[OP])->tick, t_run + 1, UINT32_MAX);
    assert_int_equal(cl_client_latest(f->cl[OP])->paused, 0);

    /* Pause: the flag comes in a snapshot of the tick the clients already have. */
    instruct(f, ICMD_PAUSE, 0);
    double t_pause = it_now();
    assert_serviced_until(f, WAIT_S, all_paused);
    double seen_after = it_now() - t_pause;
    paused_tick = cl_client_latest(f->cl[OP])->tick;
    assert_int_equal(cl_client_latest(f->cl[INS])->tick, paused_tick);
    const double dt = cl_client_welcome(f->cl[OP])->dt;
    uint64_t snaps[N_CL], same0[N_CL];
    double server_t0[N_CL], rt0[N_CL];
    for (int i = 0; i < N_CL; i++) {
        const cl_stats *st = cl_client_stats(f->cl[i]);
        snaps[i] = st->snapshots;
        same0[i] = st->snapshots_same_tick;
        server_t0[i] = cl_client_server_time(f->cl[i]);
        rt0[i] = f->last_rt[i];
    }
    printf("paused at tick %u; every view said paused %.3f s after the command\n",
           (unsigned)paused_tick, seen_after);

    /* 30 s paused, six snapshot timeouts: everyone stays, nothing advances. Halfway the
     * instructor sets the wind, a change in place at the paused tick. */
    double pause_seen_at = it_now(), end = pause_seen_at + PAUSE_S;
    int wind_sent = 0;
    while (it_now() < end) {
        service_all(f);
        for (int i = 0; i < N_CL; i++) {
            const proto_state *st = cl_client_latest(f->cl[i]);
            proto_view v;
            double rt = 0;
            assert_int_equal(st->tick, paused_tick);
            assert_int_equal(st->paused, 1);
            assert_int_equal(cl_client_view(f->cl[i], &v, &rt), 0);
            assert_int_equal(v.paused, 1);
            assert_int_equal(v.tick, paused_tick);
            /* The server's clock stands still, and so does the client's estimate of it; the
             * render time goes up to the paused tick (or stays where an extrapolation
             * before the flag came had taken it) and no further. */
            double ts = cl_client_server_time(f->cl[i]);
            double hold = fmax(server_t0[i], paused_tick * dt);
            double rt_hold = fmax(rt0[i], paused_tick * dt);
            if (!(ts <= hold) || !(rt <= rt_hold))
                fprintf(stderr, "%s: server time %.4f s (held at %.4f), render time %.4f (%.4f)\n",
                        cl_names[i], ts, hold, rt, rt_hold);
            assert_le(ts, hold);
            assert_le(rt, rt_hold);
        }
        bots_alive(f);
        if (!wind_sent && it_now() > pause_seen_at + PAUSE_S / 2) {
            instruct(f, ICMD_SET_WIND, 7.0);
            assert_serviced_until(f, WAIT_S, wind_arrived);
            wind_sent = 1;
        }
    }
    assert_that(wind_sent, "the wind was not set in the %.0f s pause", PAUSE_S);
    for (int i = 0; i < N_CL; i++) {
        const cl_stats *st = cl_client_stats(f->cl[i]);
        printf("%s during the pause: %llu same-tick snapshots, %llu newer, %llu old\n", cl_names[i],
               (unsigned long long)(st->snapshots_same_tick - same0[i]),
               (unsigned long long)(st->snapshots - snaps[i]),
               (unsigned long long)st->snapshots_old);
        assert_int_equal(st->snapshots, snaps[i]); /* no newer tick came */
        assert_gt(st->snapshots_same_tick, same0[i] + 1);
        assert_int_equal(cl_client_state(f->cl[i]), CL_STATE_JOINED);
    }
    assert_int_equal(cl_client_roster(f->cl[INS], NULL)->n, 4);
    bots_alive(f);

    /* Resume: the ticks advance again, the flag clears, everyone is still in. */
    double resume_sent_at = it_now();
    instruct(f, ICMD_RESUME, 0);
    assert_serviced_until(f, WAIT_S, all_running_past_pause);
    uint32_t t_resumed = cl_client_latest(f->cl[OP])->tick;
    run_for(f, 2.0);
    for (int i = 0; i < N_CL; i++) {
        assert_in_range(cl_client_latest(f->cl[i])->tick, t_resumed + 1, UINT32_MAX);
        assert_int_equal(cl_client_latest(f->cl[i])->paused, 0);
        assert_gt(cl_client_server_time(f->cl[i]), paused_tick * dt);
        assert_gt(f->last_rt[i], paused_tick * dt);
    }
    assert_int_equal(cl_client_roster(f->cl[INS], NULL)->n, 4);
    bots_alive(f);

    /* The bots stop cleanly when asked, and wrote nothing strange while paused. */
    for (int b = 0; b < N_BOT; b++) {
        it_term(f->bot[b]);
        char path[512];
        it_client_file(path, sizeof path, f->it.dir, bot_names[b], "err");
        assert_int_equal(it_client_wait(&f->it.ps, f->bot[b], f->it.dir, bot_names[b], WAIT_S), 0);
        char *text = it_read_file(path, NULL);
        assert_non_null(text);
        assert_not_contains(text, "timeout");
        free(text);
        assert_ge(it_file_stat(path, "same_tick"), 2);

        /* CSV: every value finite, render times never back, and standing still through
         * the pause (rows well inside it: 5 s, the client's own timeout, to let the flag
         * reach a process on a loaded machine). */
        it_client_file(path, sizeof path, f->it.dir, bot_names[b], "csv");
        it_csv c;
        assert_int_equal(it_csv_read(path, &c), 0);
        int tc = it_csv_col(&c, "t"), mc = it_csv_col(&c, "mono_s");
        assert_int_ge(tc, 0);
        assert_int_ge(mc, 0);
        int in_pause = 0;
        double t_held = NAN;
        for (int r = 0; r < c.n_rows; r++) {
            for (int k = 0; k < c.n_cols; k++)
                assert_finite(it_csv_at(&c, r, k));
            if (r > 0)
                assert_ge(it_csv_at(&c, r, tc), it_csv_at(&c, r - 1, tc));
            double mono = it_csv_at(&c, r, mc);
            if (mono > pause_seen_at + 5.0 && mono < resume_sent_at) {
                if (in_pause++ == 0)
                    t_held = it_csv_at(&c, r, tc);
                assert_dbl_eq(it_csv_at(&c, r, tc), t_held);
                /* at the paused tick, or past it by at most the extrapolation (0.25 s) */
                assert_le(t_held, paused_tick * dt + 0.25 + 1e-9);
            }
        }
        printf("%s: %d CSV rows, %d of them in the pause at t = %.4f s\n", bot_names[b], c.n_rows,
               in_pause, t_held);
        assert_int_gt(in_pause, 10);
        assert_gt(it_csv_at(&c, c.n_rows - 1, tc), paused_tick * dt);
        it_csv_free(&c);

        /* Events: parse, paused and resumed once each, no hand signal sent while paused
         * (the script's clock is server time, which stood still; one in flight as the pause
         * began may land on the paused tick). */
        it_client_file(path, sizeof path, f->it.dir, bot_names[b], "jsonl");
        static it_event ev[MAX_EV];
        int n = it_read_events(path, ev, MAX_EV);
        assert_int_gt(n, 0);
        int paused = 0, resumed = 0, wind = 0, sig_at_pause = 0, sig_total = 0;
        for (int k = 0; k < n; k++) {
            paused += strcmp(ev[k].type, "paused") == 0;
            resumed += strcmp(ev[k].type, "resumed") == 0;
            wind += strcmp(ev[k].type, "wind_set") == 0;
            if (strcmp(ev[k].type, "signal") == 0) {
                sig_total++;
                sig_at_pause += ev[k].tick == paused_tick;
            }
        }
        printf("%s: %d events, %d hand signals, %d of them at the paused tick\n", bot_names[b], n,
               sig_total, sig_at_pause);
        assert_int_equal(paused, 1);
        assert_int_equal(resumed, 1);
        assert_int_equal(wind, 1);
        assert_int_le(sig_at_pause, 1);
    }
    for (int i = 0; i < N_CL; i++)
        assert_int_equal(cl_client_state(f->cl[i]), CL_STATE_JOINED);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(
            a_paused_session_keeps_its_crew_and_shows_paused_to_everyone, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
