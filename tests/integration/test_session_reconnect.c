/*
 * test_session_reconnect.c: an operator leaves in the middle of the lift (its crane-client
 * is told to stop while the crane slews). Every viewer gets `operator_lost` for the crane,
 * the crane brakes to rest, and an operator who joins again with the same code moves it
 * again. An operator whose process dies (SIGKILL: no goodbye, like a pulled cable) is
 * found out by ENet's timeout: on a link this short within about 3 s (the server's minimum
 * peer timeout of 2 s after the last acknowledged ping, docs/server.md).
 */
#include "client.h"
#include "harness.h"

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DATA CRANE_SOURCE_DIR "/tests/integration/data/"
#define MAX_EV 256

typedef struct {
    it_procs ps;
    it_server srv;
    char dir[256];
} fixture;

static int setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    if (!f || it_tmpdir(f->dir, sizeof f->dir, "reconnect") != 0)
        return -1;
    char err[512];
    snprintf(err, sizeof err, "%s/server.err", f->dir);
    const char *args[] = {"--scenario", DATA "quick-lift.json", NULL};
    if (it_server_start(&f->ps, &f->srv, args, err, 15.0) != 0)
        return -1;
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    fixture *f = *state;
    if (f) {
        it_procs_kill_all(&f->ps);
        free(f);
    }
    return 0;
}

/* Index of the first event of this type (and a) at or after index from, or -1. */
static int find(const it_event *ev, int n, int from, const char *type, const char *a)
{
    for (int i = from; i < n; i++)
        if (strcmp(ev[i].type, type) == 0 && (!a || strcmp(ev[i].a, a) == 0))
            return i;
    return -1;
}

static void an_operator_who_leaves_mid_lift_brakes_the_crane_and_can_come_back(void **state)
{
    fixture *f = *state;
    const char *op = it_server_code(&f->srv, "operator", "TC1");
    const char *obs = it_server_code(&f->srv, "observer", NULL);
    const char *ins = it_server_code(&f->srv, "instructor", NULL);
    char path[512];
    const char *const viewer[] = {"--duration", "40", "--rate", "20", NULL};
    pid_t pv[2];
    const char *vnames[2] = {"observer", "instructor"};
    const char *vcodes[2] = {obs, ins};
    for (int i = 0; i < 2; i++) {
        pv[i] = it_client_start(&f->ps, f->srv.port, vcodes[i], vnames[i], f->dir, viewer);
        it_client_file(path, sizeof path, f->dir, vnames[i], "err");
        assert_true(it_file_wait_for(path, "joined session", 10.0));
    }

    /* 3.5 s into the quick lift the crane slews at full ramp. */
    const char *const lift[] = {"--script", DATA "quick-lift.script", "--duration", "40", NULL};
    pid_t p1 = it_client_start(&f->ps, f->srv.port, op, "first", f->dir, lift);
    it_client_file(path, sizeof path, f->dir, "first", "err");
    assert_true(it_file_wait_for(path, "joined session", 10.0));
    it_sleep(3.5);
    double t_leave = it_now();
    it_term(p1);
    assert_int_equal(it_wait(&f->ps, p1, 10.0), 0);

    /* Everyone hears of it. */
    for (int i = 0; i < 2; i++) {
        it_client_file(path, sizeof path, f->dir, vnames[i], "jsonl");
        assert_true(it_file_wait_for(path, "\"operator_lost\"", 5.0));
    }
    double lost_after = it_now() - t_leave;
    it_sleep(3.0); /* the crane brakes to rest */
    double t_back = it_now();
    const char *const resume[] = {"--script", DATA "resume.script", "--duration", "20", NULL};
    pid_t p2 = it_client_start(&f->ps, f->srv.port, op, "second", f->dir, resume);
    assert_int_equal(it_wait(&f->ps, p2, 20.0), 0);
    it_sleep(0.5);
    for (int i = 0; i < 2; i++) {
        it_term(pv[i]);
        assert_int_equal(it_wait(&f->ps, pv[i], 10.0), 0);
    }

    static it_event ev[MAX_EV];
    for (int i = 0; i < 2; i++) {
        it_client_file(path, sizeof path, f->dir, vnames[i], "jsonl");
        int n = it_read_events(path, ev, MAX_EV);
        assert_true(n > 0);
        int j1 = find(ev, n, 0, "role_joined", "first");
        assert_true(j1 >= 0);
        int lost = find(ev, n, j1, "operator_lost", "TC1");
        assert_true(lost > j1);
        int j2 = find(ev, n, lost, "role_joined", "second");
        assert_true(j2 > lost);
    }

    /* The observer's slew angle: moving when the operator left, at rest before the second
     * one joined, moving again after. */
    it_csv c;
    it_client_file(path, sizeof path, f->dir, "observer", "csv");
    assert_int_equal(it_csv_read(path, &c), 0);
    int mono = it_csv_col(&c, "mono_s"), slew = it_csv_col(&c, "TC1.slew");
    assert_true(mono >= 0 && slew >= 0);
    double at_leave = it_csv_interp(&c, mono, t_leave - 0.3, slew);
    double before = it_csv_interp(&c, mono, t_leave - 0.8, slew);
    double rest0 = it_csv_interp(&c, mono, t_back - 1.0, slew);
    double rest1 = it_csv_interp(&c, mono, t_back - 0.05, slew);
    double end = it_csv_at(&c, c.n_rows - 1, slew);
    it_csv_free(&c);
    fprintf(stderr,
            "slew %.4f -> %.4f rad while leaving, braked at %.4f (%.5f rad in the last second), "
            "%.4f after the return; operator_lost seen %.2f s after the stop request\n",
            before, at_leave, rest1, rest1 - rest0, end, lost_after);
    assert_true(fabs(at_leave - before) > 1e-3);
    assert_true(fabs(rest1 - rest0) < 1e-4);
    assert_true(fabs(end - rest1) > 0.02);
    assert_int_equal(it_server_stop(&f->ps, &f->srv, 10.0), 0);
}

/* The operator's process is killed: no disconnect reaches the server. The deadman brakes
 * the crane after 250 ms (`deadman` event); ENet's timeout on the dead peer then frees the
 * seat and tells everyone (`operator_lost`). With ENet's default minimum of 5 s and its
 * 500 ms ping this took 8.5 s on loopback; the server's 2 s minimum (sv_net.c) makes it
 * ping interval (1 s) + 2 s + the retransmissions, about 3 s. */
static void an_operator_whose_process_dies_is_reported_lost_within_5_s(void **state)
{
    fixture *f = *state;
    const char *op = it_server_code(&f->srv, "operator", "TC1");
    const char *obs = it_server_code(&f->srv, "observer", NULL);
    char path[512];
    const char *const viewer[] = {"--duration", "30", NULL};
    pid_t pv = it_client_start(&f->ps, f->srv.port, obs, "observer", f->dir, viewer);
    it_client_file(path, sizeof path, f->dir, "observer", "err");
    assert_true(it_file_wait_for(path, "joined session", 10.0));
    const char *const lift[] = {"--script", DATA "quick-lift.script", "--duration", "30", NULL};
    pid_t p1 = it_client_start(&f->ps, f->srv.port, op, "doomed", f->dir, lift);
    it_client_file(path, sizeof path, f->dir, "doomed", "err");
    assert_true(it_file_wait_for(path, "joined session", 10.0));
    it_sleep(2.0);
    double t_kill = it_now();
    it_kill(p1);
    it_wait(&f->ps, p1, 5.0); /* reaped; its status is the signal's */
    it_client_file(path, sizeof path, f->dir, "observer", "jsonl");
    assert_true(it_file_wait_for(path, "\"deadman\"", 2.0));
    double deadman_after = it_now() - t_kill;
    assert_true(it_file_wait_for(path, "\"operator_lost\"", 10.0));
    double lost_after = it_now() - t_kill;
    fprintf(stderr,
            "killed operator: deadman seen %.2f s, operator_lost %.2f s after SIGKILL "
            "(limit 5 s)\n",
            deadman_after, lost_after);
    assert_true(lost_after <= 5.0);
    it_term(pv);
    assert_int_equal(it_wait(&f->ps, pv, 10.0), 0);
    assert_int_equal(it_server_stop(&f->ps, &f->srv, 10.0), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(
            an_operator_who_leaves_mid_lift_brakes_the_crane_and_can_come_back, setup, teardown),
        cmocka_unit_test_setup_teardown(an_operator_whose_process_dies_is_reported_lost_within_5_s,
                                        setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
