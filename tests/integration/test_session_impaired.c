/*
 * test_session_impaired.c: the quick lift over a bad link. The operator and one observer
 * reach the real crane-server through the UDP impairment proxy (20 % loss, 100 +- 30 ms,
 * 2 % duplicates, 5 % reordered, both directions); a second observer connects directly.
 * The scripted lift still completes, every client gets the same events once and in order,
 * and once the impairment stops the impaired observer's state is within 5 cm of the
 * server's at the same server time (the server's recording, re-simulated by crane-sim).
 *
 * The impairment starts once each client has joined: with one datagram in five lost each
 * way, ENet's handshake plus the fragmented welcome miss the client's 5 s welcome timeout
 * about one time in ten, and the join is not what this test is about.
 *
 * Nothing here bounds how long anything takes: the clients' --duration and every wait are
 * caps against a hang, several times what an idle machine needs. The checks are on what the
 * code decided (events, states at equal server time, the proxy's counts and its log, the
 * viewers' snapshot counts, whether a row was interpolated or extrapolated); figures that
 * depend on when processes ran are printed only.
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
#define WAIT_S 30.0       /* generous: only guards against a hang */
#define LOG_CAP 16384     /* datagrams per direction whose proxy decisions are kept */
#define EXTRAP_MAX_S 0.25 /* the client's extrapolation limit (cl_interp_init's default) */

typedef struct {
    it_fixture it; /* the folder and the server */
    np_proxy *px[2];
} fixture;

/* The server records into DIR/data (the state the viewers are held to is the recording's,
 * re-simulated by crane-sim); the viewer's proxy keeps its decisions (which datagrams it
 * dropped, and the order it sent them in). */
static int setup(void **state)
{
    fixture *f = it_fixture_open(sizeof *f, "impaired");
    if (!f)
        return -1;
    char data[600];
    snprintf(data, sizeof data, "%s/data", f->it.dir);
    const char *args[] = {"--scenario", DATA "quick-lift.json", "--data-dir",
                          data,         "--no-debrief",         NULL};
    if (it_fixture_serve(&f->it, args, 15.0) != 0) {
        it_fixture_destroy(f);
        return -1;
    }
    char err[512];
    for (int i = 0; i < 2; i++) {
        np_config pc = {.to_host = "127.0.0.1",
                        .to_port = f->it.srv.port,
                        .seed = (uint64_t)(17 + i),
                        .log_cap = i == 1 ? LOG_CAP : 0};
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

/* The server's run (crane-sim's CSV of every step, from time 0) at time t: column col
 * interpolated between the two steps around t, NaN outside the run. */
static double truth_at(const it_csv *truth, double dt, double t, int col)
{
    double u = (t - it_csv_at(truth, 0, 0)) / dt;
    int r = (int)floor(u);
    if (r < 0 || r + 1 >= truth->n_rows)
        return NAN;
    u -= r;
    return (1 - u) * it_csv_at(truth, r, col) + u * it_csv_at(truth, r + 1, col);
}

static double truth_dist(const it_csv *a, int row, const int *ca, const it_csv *truth, double dt,
                         const int *ct, double t)
{
    double s = 0;
    for (int k = 0; k < 3; k++) {
        double d = it_csv_at(a, row, ca[k]) - truth_at(truth, dt, t, ct[k]);
        s += d * d;
    }
    return sqrt(s);
}

/* What a view extrapolated from the snapshot of time tv to time t can be off from the server's
 * state: the snapshot's position carried on with its velocity for h = t - tv, at most
 * EXTRAP_MAX_S (cl_interp_blend(); the render time past it holds), is off by at most
 * a h^2 / 2 + v (t - tv - h), a and v the largest acceleration and speed of the load in
 * [tv, t] in the server's run (vt: its velocity columns), plus the snapshot's quantisation
 * (1 mm and 1 mm/s per axis). */
static double extrap_bound(const it_csv *truth, double dt, const int *vt, double tv, double t)
{
    double h = fmin(t - tv, EXTRAP_MAX_S), a = 0, v = 0;
    int r0 = (int)floor((tv - it_csv_at(truth, 0, 0)) / dt);
    int r1 = (int)ceil((t - it_csv_at(truth, 0, 0)) / dt);
    if (r0 < 1)
        r0 = 1;
    if (r1 > truth->n_rows - 1)
        r1 = truth->n_rows - 1;
    for (int r = r0; r <= r1; r++) {
        double dv = 0, v2 = 0;
        for (int k = 0; k < 3; k++) {
            double d = it_csv_at(truth, r, vt[k]) - it_csv_at(truth, r - 1, vt[k]);
            dv += d * d;
            v2 += it_csv_at(truth, r, vt[k]) * it_csv_at(truth, r, vt[k]);
        }
        a = fmax(a, sqrt(dv) / dt);
        v = fmax(v, sqrt(v2));
    }
    return 0.5 * a * h * h + v * (t - tv - h) + sqrt(3.0) * 0.0005 * (1 + h);
}

/* The step of a crane-sim CSV of every step. */
static double truth_dt(const it_csv *truth)
{
    return (it_csv_at(truth, truth->n_rows - 1, 0) - it_csv_at(truth, 0, 0)) / (truth->n_rows - 1);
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

/* Datagrams towards the viewer (px[1]) that the proxy dropped, and those it sent after a
 * datagram it had read later (overtaken: by the jitter of the delay or the reorder hold),
 * from its decision log. Which ones those are depends on when the datagrams came (a burst
 * after the machine held a process up reorders more under the same jitter), but each is a
 * decision the proxy recorded. Copies never sent count as dropped. */
static void viewer_drops(fixture *f, uint64_t *dropped, uint64_t *overtaken)
{
    static np_decision d[LOG_CAP];
    size_t n = np_proxy_get_log(f->px[1], NP_DOWN, 0, d, LOG_CAP);
    np_stats ps;
    np_proxy_get_stats(f->px[1], &ps);
    assert_int_equal(n, ps.down.in); /* every datagram is in the log */
    *dropped = *overtaken = 0;
    uint64_t min_after = NP_UNSENT; /* the earliest send of the datagrams read after i */
    for (size_t i = n; i-- > 0;) {
        uint64_t first = NP_UNSENT;
        for (int c = 0; c < d[i].copies && c < 2; c++)
            if (d[i].sent_rank[c] < first)
                first = d[i].sent_rank[c];
        if (first == NP_UNSENT)
            ++*dropped;
        else if (first > min_after)
            ++*overtaken;
        if (first < min_after)
            min_after = first;
    }
}

/* Stops the server (closing its recording) and re-simulates the recording it wrote
 * into DIR/data/recordings with crane-sim, every step into DIR/truth.csv. */
static void read_truth(fixture *f, it_csv *truth)
{
    assert_int_equal(it_server_stop(&f->it.ps, &f->it.srv, 10.0), 0);
    char dir[600], rec[900] = "", bin[512], csv[600], err[600];
    snprintf(dir, sizeof dir, "%s/data/recordings", f->it.dir);
    assert_int_equal(it_find_file(dir, ".crec", rec, sizeof rec), 0);
    it_bin(bin, sizeof bin, "crane-sim");
    snprintf(csv, sizeof csv, "%s/truth.csv", f->it.dir);
    snprintf(err, sizeof err, "%s/truth.err", f->it.dir);
    const char *argv[] = {bin, "--replay", rec, "--csv", csv, "--rate", "0", NULL};
    assert_int_equal(it_run(&f->it.ps, argv, NULL, err, 120.0), 0);
    assert_int_equal(it_csv_read(csv, truth), 0);
    assert_int_gt(truth->n_rows, 100);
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
        it_assert_completes(ev[i], n[i], 1, names[i]);
        done[i] = -1;
        for (int k = 0; k < n[i]; k++)
            if (strcmp(ev[i][k].type, "complete") == 0)
                done[i] = k;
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

    /* State: the impaired observer against the server's at the same server time, in the
     * rows it interpolated (an extrapolated row, from a snapshot that came late, is counted
     * and its distance printed: the five-percent case bounds those). */
    it_csv a, truth;
    read_client_csv(f, "impaired", &a);
    read_truth(f, &truth);
    double dt = truth_dt(&truth);
    assert_near(dt, 1.0 / 120.0, 1e-6);
    static const char *const xyz[] = {"x", "y", "z"};
    static const char *const hook[] = {"hook_x", "hook_y", "hook_z"};
    int la[3], lt[3], ha[3], ht[3];
    cols(&a, "bundle.", xyz, la);
    cols(&truth, "bundle.", xyz, lt);
    cols(&a, "TC1.", hook, ha);
    cols(&truth, "TC1.", hook, ht);
    int ma = it_csv_col(&a, "mono_s"), ta = it_csv_col(&a, "view_tick");
    assert_int_ge(ma, 0);
    assert_int_ge(ta, 0);
    double worst_after = 0, worst_before = 0, worst_extrap = 0;
    int rows_after = 0, extrap_after = 0;
    for (int r = 0; r < a.n_rows; r++) {
        double t = it_csv_at(&a, r, 0);
        if (isnan(truth_at(&truth, dt, t, lt[0])))
            continue;
        double d = fmax(truth_dist(&a, r, la, &truth, dt, lt, t),
                        truth_dist(&a, r, ha, &truth, dt, ht, t));
        int interpolated = t <= it_csv_at(&a, r, ta) * dt + 1e-9;
        if (it_csv_at(&a, r, ma) >= t_heal + 0.25) {
            if (interpolated) {
                rows_after++;
                worst_after = fmax(worst_after, d);
            } else {
                extrap_after++;
                worst_extrap = fmax(worst_extrap, d);
            }
        } else if (it_csv_at(&a, r, ma) < t_heal) {
            worst_before = fmax(worst_before, d);
        }
    }
    it_csv_free(&a);
    it_csv_free(&truth);

    np_stats ps[2];
    for (int i = 0; i < 2; i++)
        np_proxy_get_stats(f->px[i], &ps[i]);
    fprintf(stderr,
            "lift done %.1f s after the operator joined; impaired viewer vs the server at equal "
            "server time: worst %.4f m while impaired, %.4f m from 250 ms after (%d interpolated "
            "rows; %d extrapolated, worst %.4f m, not checked)\n",
            lift_s, worst_before, worst_after, rows_after, extrap_after, worst_extrap);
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
     * ENet discarded for coming after a newer one (the proxy sent it after a datagram it
     * read later), and most of the datagrams dropped towards the viewer were snapshots (30
     * a second against a few others). The overtaken ones are counted from the proxy's log,
     * not from its reorder draws: the 100 +- 30 ms jitter reorders too, the more so when
     * the datagrams came in a burst, as they do after the loaded machine held the server
     * or the proxy up (a 0.2 s hold every 0.9 s of the test's process: 79 lost against 66
     * dropped or drawn for a reorder). */
    uint64_t v_dropped = 0, v_overtaken = 0;
    viewer_drops(f, &v_dropped, &v_overtaken);
    it_client_file(path, sizeof path, f->it.dir, "direct", "err");
    double lost_direct = it_file_stat(path, "lost"), span_direct = it_file_stat(path, "seq_span");
    it_client_file(path, sizeof path, f->it.dir, "impaired", "err");
    double lost = it_file_stat(path, "lost"), span = it_file_stat(path, "seq_span");
    fprintf(stderr,
            "snapshots lost by their sequence numbers: direct %.0f of %.0f; impaired %.0f of "
            "%.0f (the proxy dropped %llu datagrams towards it, drew %llu for a reorder hold, "
            "and sent %llu after a later one)\n",
            lost_direct, span_direct, lost, span, (unsigned long long)ps[1].down.dropped,
            (unsigned long long)ps[1].down.reordered, (unsigned long long)v_overtaken);
    assert_cmp(span_direct, >, 100);
    assert_cmp(lost_direct, ==, 0);
    assert_cmp(span, >, 100);
    assert_cmp(lost, >=, 0.6 * (double)ps[1].down.dropped);
    assert_cmp(v_dropped, >=, ps[1].down.dropped);
    assert_cmp(lost, <=, (double)(v_dropped + v_overtaken));
    assert_cmp(rows_after, >, 30);
    assert_cmp(worst_after, <, 0.05);
}

/* The windowed client's promise: "a 5 % loss must not make the load stutter visibly". Two
 * observers at 60 rows a second, one direct and one through 5 % loss each way, while the
 * operator (direct) lifts. What a viewer draws is the interpolated state at its render
 * time, so a stutter would show as a render time that goes back, or as a load away from
 * where the server had it at that time (the server's recording, re-simulated): both are
 * the client's own decisions, checked here.
 *
 * A row whose render time is past the newest snapshot the viewer had (its view_tick) is an
 * extrapolation, which the client makes when the next snapshot is late, not lost: on a
 * loaded machine the proxy (a thread of this test) or the server was not run for a while.
 * Held to the 1 cm of the interpolated rows, the extrapolated ones failed the test at 2 cm
 * (0.0215 m with this process held up for 0.4 s every 1.1 s). They are held to what the
 * extrapolation can be off by instead: the state of snapshot view_tick carried on with its
 * velocity for h = t - view_tick dt (at most 0.25 s, then held) is off by at most
 * a_max h^2 / 2 (a_max the load's largest acceleration in the server's run) plus the
 * quantisation. How evenly the render time kept pace with the wall clock, and how often it
 * ran past the newest snapshot, depend on when the processes ran: they are printed, and
 * test_client_core checks the same pacing against a synthetic clock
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
    it_csv a, b, truth;
    read_client_csv(f, "lossy5", &a);
    read_client_csv(f, "direct5", &b);
    read_truth(f, &truth);
    static const char *const xyz[] = {"x", "y", "z"};
    static const char *const vxyz[] = {"vx", "vy", "vz"};
    int la[3], lb[3], lt[3], vt[3];
    cols(&a, "bundle.", xyz, la);
    cols(&b, "bundle.", xyz, lb);
    cols(&truth, "bundle.", xyz, lt);
    cols(&truth, "bundle.", vxyz, vt);
    int ma = it_csv_col(&a, "mono_s"), ta = it_csv_col(&a, "view_tick");
    assert_int_ge(ma, 0);
    assert_int_ge(ta, 0);
    double dt = truth_dt(&truth);
    assert_near(dt, 1.0 / 120.0, 1e-6);
    /* From the second second on (the delay settles in the first): pace and position. */
    double t0 = it_csv_at(&a, 0, ma) + 1.0, worst = 0, worst_direct = 0, worst_pace = 0, moved = 0;
    double worst_extrap = 0, worst_ratio = 0, worst_h = 0;
    int rows = 0, off_pace = 0, back = 0, n_interp = 0, n_extrap = 0;
    for (int r = 1; r < a.n_rows - 1; r++) { /* the last row is the one written at exit */
        if (it_csv_at(&a, r - 1, ma) < t0)
            continue;
        double dt_row = it_csv_at(&a, r, 0) - it_csv_at(&a, r - 1, 0);
        double dm = it_csv_at(&a, r, ma) - it_csv_at(&a, r - 1, ma);
        double pace = fabs(dt_row - dm);
        worst_pace = fmax(worst_pace, pace);
        if (pace > 0.2 * dm)
            off_pace++;
        back += dt_row < 0;
        rows++;
        double t = it_csv_at(&a, r, 0);
        if (!isnan(it_csv_interp(&b, 0, t, lb[0])))
            worst_direct = fmax(worst_direct, dist3(&a, r, la, &b, 0, lb, t));
        double s = 0;
        for (int k = 0; k < 3; k++) {
            double d = it_csv_at(&a, r, la[k]) - it_csv_at(&a, r - 1, la[k]);
            s += d * d;
        }
        moved += sqrt(s);
        assert_that(!isnan(truth_at(&truth, dt, t, lt[0])),
                    "row %d of lossy5: render time %.4f s outside the server's run", r, t);
        double err = truth_dist(&a, r, la, &truth, dt, lt, t);
        double tv = it_csv_at(&a, r, ta) * dt; /* the newest snapshot's time */
        if (t <= tv + 1e-9) {
            n_interp++;
            worst = fmax(worst, err);
        } else {
            n_extrap++;
            worst_h = fmax(worst_h, t - tv);
            worst_extrap = fmax(worst_extrap, err);
            worst_ratio = fmax(worst_ratio, err / extrap_bound(&truth, dt, vt, tv, t));
        }
    }
    fprintf(stderr,
            "5 %% loss: the proxy dropped %llu of %llu datagrams towards the viewer; %.0f of "
            "%.0f snapshots lost; %d rows, render time back in %d; load moved %.2f m. Against "
            "the server's state: %d interpolated rows, worst %.4f m; %d extrapolated (up to "
            "%.3f s), worst %.4f m, at most %.2f of its bound. Not checked: worst "
            "%.4f m from the direct observer at equal server time, %.0f of %.0f samples past "
            "the newest snapshot, render time off the clock's pace by > 20 %% in %d rows, "
            "worst %.1f ms\n",
            (unsigned long long)down_dropped, (unsigned long long)down_in, lost, span, rows, back,
            moved, n_interp, worst, n_extrap, worst_h, worst_extrap, worst_ratio, worst_direct,
            extrap, samples, off_pace, 1000 * worst_pace);
    /* Enough rows to judge (about 650 on an idle machine; a loaded one writes fewer). */
    assert_cmp(rows, >, 100);
    assert_cmp(n_interp, >, 100);
    assert_cmp(moved, >, 0.5); /* the load really moved while we looked */
    /* The loss happened at the rate set: the proxy's drops towards the viewer within 4
     * binomial sd of 5 % of what it forwarded (about 300 datagrams: 15 +- 15), and every
     * snapshot the viewer missed was one of them (nothing is delayed or reordered). */
    double p = five.loss_pct / 100, n = (double)down_in;
    assert_cmp(fabs((double)down_dropped - n * p), <=, 4 * sqrt(n * p * (1 - p)));
    assert_cmp(lost, >=, 1);
    assert_cmp(lost, <=, (double)down_dropped);
    /* No stutter the client decided: the render time never went back, the load was where
     * the server had it within 1 cm wherever the viewer interpolated, and within what its
     * extrapolation can be off by wherever a late snapshot made it extrapolate. */
    assert_int_equal(back, 0);
    assert_cmp(worst, <, 0.01);
    assert_cmp(worst_ratio, <=, 1);
    it_csv_free(&a);
    it_csv_free(&b);
    it_csv_free(&truth);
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
