/*
 * test_session_lift.c: the headline test. The real crane-server runs the quick lift; an
 * operator, two signal persons and an instructor join as real crane-client --headless
 * processes; the operator's script completes the lift. All four see the same events in the
 * same order, each once, and end on the same state as the server's completion point.
 * Every client stops when the lift completes; their --duration and the waits only guard
 * against a hang, and the wall-clock figures at the end are printed, not checked.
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
#define SCRIPT CRANE_SOURCE_DIR "/tests/integration/data/quick-lift.script"
#define SIGNALS CRANE_SOURCE_DIR "/tests/integration/data/signals.script"
#define MAX_EV 256
#define WAIT_S 30.0 /* generous: only guards against a hang */

typedef it_fixture fixture;

static int setup(void **state)
{
    *state = it_fixture_create(sizeof(fixture), "lift", SCENARIO);
    return *state ? 0 : -1;
}

static int index_of_type(const it_event *ev, int n, const char *type)
{
    for (int i = 0; i < n; i++)
        if (strcmp(ev[i].type, type) == 0)
            return i;
    return -1;
}

static int count_type(const it_event *ev, int n, const char *type, const char *a)
{
    int k = 0;
    for (int i = 0; i < n; i++)
        if (strcmp(ev[i].type, type) == 0 && (!a || strcmp(ev[i].a, a) == 0))
            k++;
    return k;
}

static double col_last(const it_csv *c, const char *name)
{
    int k = it_csv_col(c, name);
    assert_int_ge(k, 0);
    return it_csv_at(c, c->n_rows - 1, k);
}

static void an_operator_two_signal_persons_and_an_instructor_share_one_lift(void **state)
{
    fixture *f = *state;
    const char *op = it_server_code(&f->srv, "operator", "TC1");
    const char *sig = it_server_code(&f->srv, "signal", NULL);
    const char *ins = it_server_code(&f->srv, "instructor", NULL);
    assert_non_null(op);
    assert_non_null(sig);
    assert_non_null(ins);

    static const char *const names[4] = {"instructor", "ground", "roof", "operator"};
    const char *codes[4] = {ins, sig, sig, op};
    /* The lift takes about 15 s; --duration only caps a run that would never complete. */
    const char *const viewer_args[] = {"--duration", "120", "--rate", "20", NULL};
    const char *const signal_args[] = {"--duration", "120",   "--rate", "20",
                                       "--script",   SIGNALS, NULL};
    const char *const script_args[] = {"--duration", "120",  "--rate", "20",
                                       "--script",   SCRIPT, NULL};
    pid_t pid[4];
    char path[512];
    /* Viewers first, so that the whole lift happens in front of them. */
    for (int i = 0; i < 3; i++) {
        pid[i] = it_client_join(&f->ps, f->srv.port, codes[i], names[i], f->dir,
                                i == 0 ? viewer_args : signal_args, WAIT_S);
        assert_int_gt(pid[i], 0);
    }
    double t0 = it_now();
    pid[3] = it_client_start(&f->ps, f->srv.port, op, names[3], f->dir, script_args);
    assert_int_gt(pid[3], 0);
    for (int i = 3; i >= 0; i--) {
        assert_int_equal(it_client_wait(&f->ps, pid[i], f->dir, names[i], 150.0), 0);
    }
    double wall = it_now() - t0;

    /* Events: each client's list has consecutive seqs, one `complete`; from the first seq
     * all four had, the lists are identical up to and including `complete`. */
    static it_event ev[4][MAX_EV];
    int n[4], done[4];
    for (int i = 0; i < 4; i++) {
        it_client_file(path, sizeof path, f->dir, names[i], "jsonl");
        n[i] = it_read_events(path, ev[i], MAX_EV);
        assert_int_gt(n[i], 0);
        for (int k = 1; k < n[i]; k++)
            assert_int_equal(ev[i][k].seq, ev[i][k - 1].seq + 1);
        it_assert_completes(ev[i], n[i], 1, names[i]);
        done[i] = index_of_type(ev[i], n[i], "complete");
    }
    int start[4];
    const it_event *lists[4] = {ev[0], ev[1], ev[2], ev[3]};
    char why[512];
    int len = it_events_agree(lists, done, 4, start, why, sizeof why);
    if (len < 0)
        fail_msg("the clients saw different events: %s", why);
    /* The operator joined last: everyone saw it join, and the four signals of each signal
     * person, which start 2 s after their joins. */
    const it_event *evs = &ev[0][start[0]];
    assert_int_equal(count_type(evs, len, "role_joined", "operator"), 1);
    assert_int_equal(count_type(evs, len, "signal", "ground"), 4);
    assert_int_equal(count_type(evs, len, "signal", "roof"), 4);

    /* Final states: every client's last row is the resting load where the server saw it
     * complete, within 5 cm, and the hooks agree with the operator's. */
    const it_event *complete = &ev[3][done[3]];
    assert_that(complete->has_point, "the complete event of tick %u (seq %u) has no point",
                (unsigned)complete->tick, (unsigned)complete->seq);
    it_csv csv[4];
    for (int i = 0; i < 4; i++) {
        it_client_file(path, sizeof path, f->dir, names[i], "csv");
        assert_int_equal(it_csv_read(path, &csv[i]), 0);
        assert_gt(csv[i].n_rows, 100);
        double dx = col_last(&csv[i], "bundle.x") - complete->point[0];
        double dy = col_last(&csv[i], "bundle.y") - complete->point[1];
        double dz = col_last(&csv[i], "bundle.z") - complete->point[2];
        double d = sqrt(dx * dx + dy * dy + dz * dz);
        fprintf(stderr, "%-10s final load %.4f m from the server's completion point\n", names[i],
                d);
        assert_lt(d, 0.05);
    }
    for (int i = 0; i < 3; i++) {
        double dx = col_last(&csv[i], "TC1.hook_x") - col_last(&csv[3], "TC1.hook_x");
        double dy = col_last(&csv[i], "TC1.hook_y") - col_last(&csv[3], "TC1.hook_y");
        double dz = col_last(&csv[i], "TC1.hook_z") - col_last(&csv[3], "TC1.hook_z");
        assert_lt(sqrt(dx * dx + dy * dy + dz * dz), 0.05);
    }
    for (int i = 0; i < 4; i++)
        it_csv_free(&csv[i]);

    /* Figures for the notes. */
    for (int i = 0; i < 4; i++) {
        it_client_file(path, sizeof path, f->dir, names[i], "err");
        fprintf(stderr,
                "%-10s snapshots %.0f (avg %.0f B, max %.0f B), event lag avg %.1f ms max %.1f "
                "ms, wire in %.0f B/s out %.0f B/s\n",
                names[i], it_file_stat(path, "snapshots"), it_file_stat(path, "bytes_avg"),
                it_file_stat(path, "bytes_max"), it_file_stat(path, "event_lag_ms_avg"),
                it_file_stat(path, "event_lag_ms_max"), it_file_stat(path, "wire_in") / wall,
                it_file_stat(path, "wire_out") / wall);
    }
    fprintf(stderr, "lift completed at tick %u, %.1f s after the operator started\n",
            (unsigned)complete->tick, wall);
    assert_int_equal(it_server_stop(&f->ps, &f->srv, 10.0), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(
            an_operator_two_signal_persons_and_an_instructor_share_one_lift, setup,
            it_fixture_teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
