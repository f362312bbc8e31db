/*
 * test_session_impaired.c: the quick lift over a bad link. The operator and one observer
 * reach the real crane-server through the UDP impairment proxy (20 % loss, 100 +- 30 ms,
 * 2 % duplicates, 5 % reordered, both directions); a second observer connects directly.
 * The scripted lift still completes, every client gets the same events once and in order,
 * and once the impairment stops the impaired observer's state is within 5 cm of the
 * direct one's at the same server time.
 *
 * The impairment starts once each client has joined: with one datagram in five lost each
 * way, ENet's handshake plus the fragmented welcome miss the client's 5 s welcome timeout
 * about one time in ten, and the join is not what this test is about.
 *
 * Nothing here bounds how long anything takes: the clients' --duration and every wait are
 * caps against a hang, several times what an idle machine needs. The checks are on what the
 * code decided (events, states at equal server time, the proxy's counts, the viewers'
 * snapshot counts); figures that depend on when processes ran are printed only.
 */
#include "client.h"
#include "harness.h"
#include "netproxy.h"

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

#define DATA CRANE_SOURCE_DIR "/tests/integration/data/"
#define MAX_EV 256
#define WAIT_S 30.0 /* generous: only guards against a hang */

typedef struct {
    it_fixture it; /* the folder and the server */
    np_proxy *px[2];
} fixture;

static int setup(void **state)
{
    fixture *f = it_fixture_create(sizeof *f, "impaired", DATA "quick-lift.json");
    if (!f)
        return -1;
    char err[512];
    for (int i = 0; i < 2; i++) {
        np_config pc = {
            .to_host = "127.0.0.1", .to_port = f->it.srv.port, .seed = (uint64_t)(17 + i)};
        if (np_proxy_start(&pc, &f->px[i], err, sizeof err) != 0) {
            fprintf(stderr, "proxy: %s\n", err);
            /* cmocka runs no teardown after a failed setup */
            np_proxy_stop(f->px[0]);
            it_fixture_destroy(f);
            return -1;
        }
    }
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    fixture *f = *state;
    if (f) {
        it_fixture_stop(&f->it); /* the clients first, then their proxies */
        for (int i = 0; i < 2; i++)
            np_proxy_stop(f->px[i]);
        it_fixture_destroy(f);
    }
    return 0;
}

static double dist3(const it_csv *a, int row, const int *ca, const it_csv *b, int tb, const int *cb,
                    double t)
{
    double s = 0;
    for (int k = 0; k < 3; k++) {
        double d = it_csv_at(a, row, ca[k]) - it_csv_interp(b, tb, t, cb[k]);
        s += d * d;
    }
    return sqrt(s);
}

static void cols(const it_csv *c, const char *prefix, const char *const *suffix, int *out)
{
    char name[64];
    for (int k = 0; k < 3; k++) {
        snprintf(name, sizeof name, "%s%s", prefix, suffix[k]);
        out[k] = it_csv_col(c, name);
        assert_int_ge(out[k], 0);
    }
}

/* Two observers with the same arguments, `direct` to the server and `impaired` through the
 * viewer's proxy (px[1]); returns once both have joined. */
/* Reads the CSV that client `name` wrote into the test's folder. */
static void read_client_csv(const fixture *f, const char *name, it_csv *c)
{
    char path[512];
    it_client_file(path, sizeof path, f->it.dir, name, "csv");
    assert_int_equal(it_csv_read(path, c), 0);
}

static void start_observers(fixture *f, const char *const *args, const char *direct,
                            const char *impaired, pid_t pid[2])
{
    const char *obs = it_server_code(&f->it.srv, "observer", NULL);
    char path[512];
    pid[0] = it_client_start(&f->it.ps, f->it.srv.port, obs, direct, f->it.dir, args);
    pid[1] = it_client_start(&f->it.ps, np_proxy_port(f->px[1]), obs, impaired, f->it.dir, args);
    const char *names[2] = {direct, impaired};
    for (int i = 0; i < 2; i++) {
        it_client_file(path, sizeof path, f->it.dir, names[i], "err");
        it_assert_file_wait_for(path, "joined session", WAIT_S);
    }
}

static void the_lift_survives_loss_delay_duplicates_and_reordering(void **state)
{
    fixture *f = *state;
    const char *op = it_server_code(&f->it.srv, "operator", "TC1");
    char path[512];
    /* The lift takes about 15 s; --duration only caps a run that would never complete. */
    const char *const viewer[] = {"--duration", "120", "--rate", "30", NULL};
    pid_t obs_pid[2];
    start_observers(f, viewer, "direct", "impaired", obs_pid);
    pid_t clean = obs_pid[0], impaired = obs_pid[1];
    const np_impair bad = {
        .loss_pct = 20, .delay_ms = 100, .jitter_ms = 30, .dup_pct = 2, .reorder_pct = 5};
    np_proxy_set(f->px[1], &bad, &bad);

    const char *const lift[] = {
        "--script", DATA "quick-lift.script", "--duration", "120", "--rate", "30", NULL};
    pid_t oper =
        it_client_join(&f->it.ps, np_proxy_port(f->px[0]), op, "operator", f->it.dir, lift, WAIT_S);
    assert_int_gt(oper, 0);
    np_proxy_set(f->px[0], &bad, &bad);
    double t_join = it_now();

    /* Ten seconds in, the load is being lowered: the link heals. */
    it_sleep(10.0);
    np_impair good = {0};
    np_proxy_set(f->px[0], &good, &good);
    np_proxy_set(f->px[1], &good, &good);
    double t_heal = it_now();

    pid_t pid[3] = {oper, impaired, clean};
    const char *names[3] = {"operator", "impaired", "direct"};
    for (int i = 0; i < 3; i++) {
        assert_int_equal(it_client_wait(&f->it.ps, pid[i], f->it.dir, names[i], 150.0), 0);
    }
    double lift_s = it_now() - t_join;

    /* Events: once each, in order, the same for all three, `complete` among them. */
    static it_event ev[3][MAX_EV];
    int n[3], done[3];
    uint32_t common = 0;
    for (int i = 0; i < 3; i++) {
        it_client_file(path, sizeof path, f->it.dir, names[i], "jsonl");
        n[i] = it_read_events(path, ev[i], MAX_EV);
        assert_int_gt(n[i], 0);
        for (int k = 1; k < n[i]; k++)
            assert_int_equal(ev[i][k].seq, ev[i][k - 1].seq + 1);
        done[i] = -1;
        for (int k = 0; k < n[i]; k++)
            if (strcmp(ev[i][k].type, "complete") == 0) {
                assert_int_equal(done[i], -1);
                done[i] = k;
            }
        assert_int_ge(done[i], 0);
        if (ev[i][0].seq > common)
            common = ev[i][0].seq;
    }
    for (int i = 1; i < 3; i++) {
        int s0 = (int)(common - ev[0][0].seq), si = (int)(common - ev[i][0].seq);
        assert_int_equal(done[i] - si, done[0] - s0);
        for (int k = 0; k <= done[0] - s0; k++) {
            assert_int_equal(ev[0][s0 + k].seq, ev[i][si + k].seq);
            assert_int_equal(ev[0][s0 + k].tick, ev[i][si + k].tick);
            assert_string_equal(ev[0][s0 + k].type, ev[i][si + k].type);
            assert_string_equal(ev[0][s0 + k].a, ev[i][si + k].a);
        }
    }

    /* State: the impaired observer against the direct one at the same server time. */
    it_csv a, b;
    read_client_csv(f, "impaired", &a);
    read_client_csv(f, "direct", &b);
    static const char *const xyz[] = {"x", "y", "z"};
    static const char *const hook[] = {"hook_x", "hook_y", "hook_z"};
    int la[3], lb[3], ha[3], hb[3];
    cols(&a, "bundle.", xyz, la);
    cols(&b, "bundle.", xyz, lb);
    cols(&a, "TC1.", hook, ha);
    cols(&b, "TC1.", hook, hb);
    int ma = it_csv_col(&a, "mono_s");
    double worst_after = 0, worst_before = 0;
    int rows_after = 0;
    for (int r = 0; r < a.n_rows; r++) {
        double t = it_csv_at(&a, r, 0);
        if (isnan(it_csv_interp(&b, 0, t, lb[0])))
            continue;
        double d = fmax(dist3(&a, r, la, &b, 0, lb, t), dist3(&a, r, ha, &b, 0, hb, t));
        if (it_csv_at(&a, r, ma) >= t_heal + 0.25) {
            rows_after++;
            worst_after = fmax(worst_after, d);
        } else if (it_csv_at(&a, r, ma) < t_heal) {
            worst_before = fmax(worst_before, d);
        }
    }
    it_csv_free(&a);
    it_csv_free(&b);

    np_stats ps[2];
    for (int i = 0; i < 2; i++)
        np_proxy_get_stats(f->px[i], &ps[i]);
    fprintf(stderr,
            "lift done %.1f s after the operator joined; impaired viewer vs direct at equal "
            "server time: worst %.4f m while impaired, %.4f m from 250 ms after (%d rows)\n",
            lift_s, worst_before, worst_after, rows_after);
    for (int i = 0; i < 2; i++)
        fprintf(stderr,
                "proxy %s: up %llu in, %llu dropped, %llu dup, %llu reordered; down %llu in, "
                "%llu dropped, %llu dup, %llu reordered\n",
                i ? "viewer" : "operator", (unsigned long long)ps[i].up.in,
                (unsigned long long)ps[i].up.dropped, (unsigned long long)ps[i].up.duplicated,
                (unsigned long long)ps[i].up.reordered, (unsigned long long)ps[i].down.in,
                (unsigned long long)ps[i].down.dropped, (unsigned long long)ps[i].down.duplicated,
                (unsigned long long)ps[i].down.reordered);
    for (int i = 0; i < 3; i++) {
        it_client_file(path, sizeof path, f->it.dir, names[i], "err");
        fprintf(stderr,
                "%-9s snapshots %.0f, old %.0f, no baseline %.0f, full %.0f, events %.0f, "
                "delay %.0f ms, jitter %.1f ms, event lag max %.0f ms\n",
                names[i], it_file_stat(path, "snapshots"), it_file_stat(path, "old"),
                it_file_stat(path, "no_baseline"), it_file_stat(path, "full"),
                it_file_stat(path, "events"), it_file_stat(path, "delay_ms"),
                it_file_stat(path, "jitter_ms"), it_file_stat(path, "event_lag_ms_max"));
    }
    assert_cmp(ps[0].up.dropped, >, 0);
    assert_cmp(ps[0].down.dropped, >, 0);
    /* Lost snapshots, counted by each viewer from the snapshots' sequence byte: none on
     * the direct link; on the impaired one, each was a datagram the proxy dropped or one
     * ENet discarded for coming after a newer one (reordered), and most of the datagrams
     * dropped towards the viewer were snapshots (30 a second against a few others). */
    it_client_file(path, sizeof path, f->it.dir, "direct", "err");
    double lost_direct = it_file_stat(path, "lost"), span_direct = it_file_stat(path, "seq_span");
    it_client_file(path, sizeof path, f->it.dir, "impaired", "err");
    double lost = it_file_stat(path, "lost"), span = it_file_stat(path, "seq_span");
    fprintf(stderr,
            "snapshots lost by their sequence numbers: direct %.0f of %.0f; impaired %.0f of "
            "%.0f (the proxy dropped %llu datagrams towards it and reordered %llu)\n",
            lost_direct, span_direct, lost, span, (unsigned long long)ps[1].down.dropped,
            (unsigned long long)ps[1].down.reordered);
    assert_cmp(span_direct, >, 100);
    assert_cmp(lost_direct, ==, 0);
    assert_cmp(span, >, 100);
    assert_cmp(lost, >=, 0.6 * (double)ps[1].down.dropped);
    assert_cmp(lost, <=, (double)(ps[1].down.dropped + ps[1].down.reordered));
    assert_cmp(rows_after, >, 30);
    assert_cmp(worst_after, <, 0.05);
    assert_int_equal(it_server_stop(&f->it.ps, &f->it.srv, 10.0), 0);
}

/* The windowed client's promise: "a 5 % loss must not make the load stutter visibly". Two
 * observers at 60 rows a second, one direct and one through 5 % loss each way, while the
 * operator (direct) lifts. What a viewer draws is the interpolated state at its render
 * time, so a stutter would show as a render time that goes back, or as a load away from
 * where the direct observer has it at the same server time: both are the client's own
 * decisions, checked here. How evenly the render time kept pace with the wall clock, and
 * how often it ran past the newest snapshot, also depend on when the processes were
 * scheduled and the datagrams came, so on a loaded machine they say little about the code:
 * they are printed, and test_client_core checks the same pacing against a synthetic clock
 * (a_lost_snapshot_slows_the_render_time_but_never_stops_it: 20 Hz, 5 % lost, every frame
 * within 10 % of its step). */
static void five_percent_loss_does_not_make_the_load_stutter(void **state)
{
    fixture *f = *state;
    const char *op = it_server_code(&f->it.srv, "operator", "TC1");
    char path[512];
    const char *const viewer[] = {"--duration", "12", "--rate", "60", NULL};
    np_stats ps0;
    np_proxy_get_stats(f->px[1], &ps0);
    const np_impair five = {.loss_pct = 5};
    np_proxy_set(f->px[1], &five, &five);
    pid_t obs_pid[2];
    start_observers(f, viewer, "direct5", "lossy5", obs_pid);
    pid_t direct = obs_pid[0], lossy = obs_pid[1];
    const char *const lift[] = {
        "--script", DATA "quick-lift.script", "--duration", "12", "--rate", "30", NULL};
    pid_t oper = it_client_start(&f->it.ps, f->it.srv.port, op, "operator5", f->it.dir, lift);
    pid_t pid[3] = {oper, lossy, direct};
    for (int i = 0; i < 3; i++)
        assert_int_equal(it_wait(&f->it.ps, pid[i], 120.0), 0);
    np_stats ps;
    np_proxy_get_stats(f->px[1], &ps);
    uint64_t down_in = ps.down.in - ps0.down.in, down_dropped = ps.down.dropped - ps0.down.dropped;

    it_client_file(path, sizeof path, f->it.dir, "lossy5", "err");
    double lost = it_file_stat(path, "lost"), span = it_file_stat(path, "seq_span");
    double samples = it_file_stat(path, "samples"), extrap = it_file_stat(path, "extrap");
    it_csv a, b;
    read_client_csv(f, "lossy5", &a);
    read_client_csv(f, "direct5", &b);
    static const char *const xyz[] = {"x", "y", "z"};
    int la[3], lb[3];
    cols(&a, "bundle.", xyz, la);
    cols(&b, "bundle.", xyz, lb);
    int ma = it_csv_col(&a, "mono_s");
    /* From the second second on (the delay settles in the first): pace and position. */
    double t0 = it_csv_at(&a, 0, ma) + 1.0, worst = 0, worst_pace = 0, moved = 0;
    int rows = 0, off_pace = 0, back = 0;
    for (int r = 1; r < a.n_rows - 1; r++) { /* the last row is the one written at exit */
        if (it_csv_at(&a, r - 1, ma) < t0)
            continue;
        double dt = it_csv_at(&a, r, 0) - it_csv_at(&a, r - 1, 0);
        double dm = it_csv_at(&a, r, ma) - it_csv_at(&a, r - 1, ma);
        double pace = fabs(dt - dm);
        worst_pace = fmax(worst_pace, pace);
        if (pace > 0.2 * dm)
            off_pace++;
        back += dt < 0;
        rows++;
        double t = it_csv_at(&a, r, 0);
        if (!isnan(it_csv_interp(&b, 0, t, lb[0])))
            worst = fmax(worst, dist3(&a, r, la, &b, 0, lb, t));
        double s = 0;
        for (int k = 0; k < 3; k++) {
            double d = it_csv_at(&a, r, la[k]) - it_csv_at(&a, r - 1, la[k]);
            s += d * d;
        }
        moved += sqrt(s);
    }
    fprintf(stderr,
            "5 %% loss: the proxy dropped %llu of %llu datagrams towards the viewer; %.0f of "
            "%.0f snapshots lost; %d rows, render time back in %d; load moved %.2f m, worst "
            "%.4f m from the direct observer at equal server time. Timing (not checked): "
            "%.0f of %.0f samples past the newest snapshot, render time off the clock's pace "
            "by > 20 %% in %d rows, worst %.1f ms\n",
            (unsigned long long)down_dropped, (unsigned long long)down_in, lost, span, rows, back,
            moved, worst, extrap, samples, off_pace, 1000 * worst_pace);
    /* Enough rows to judge (about 650 on an idle machine; a loaded one writes fewer). */
    assert_cmp(rows, >, 100);
    assert_cmp(moved, >, 0.5); /* the load really moved while we looked */
    /* The loss happened at the rate set: the proxy's drops towards the viewer within 4
     * binomial sd of 5 % of what it forwarded (about 300 datagrams: 15 +- 15), and every
     * snapshot the viewer missed was one of them (nothing is delayed or reordered). */
    double p = five.loss_pct / 100, n = (double)down_in;
    assert_cmp(fabs((double)down_dropped - n * p), <=, 4 * sqrt(n * p * (1 - p)));
    assert_cmp(lost, >=, 1);
    assert_cmp(lost, <=, (double)down_dropped);
    /* No stutter the client decided: the render time never went back, and the load was
     * where the direct observer had it at the same server time, within 1 cm. */
    assert_int_equal(back, 0);
    assert_cmp(worst, <, 0.01);
    it_csv_free(&a);
    it_csv_free(&b);
    assert_int_equal(it_server_stop(&f->it.ps, &f->it.srv, 10.0), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(five_percent_loss_does_not_make_the_load_stutter, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(the_lift_survives_loss_delay_duplicates_and_reordering,
                                        setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
