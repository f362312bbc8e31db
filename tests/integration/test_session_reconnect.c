/*
 * test_session_reconnect.c: an operator leaves in the middle of the lift (its crane-client
 * is told to stop while the crane slews). Every viewer gets `operator_lost` for the crane,
 * the crane brakes to rest, and an operator who joins again with the same code moves it
 * again. An operator whose process dies (SIGKILL: no goodbye, like a pulled cable) is
 * braked by the deadman and then found out by ENet's timeout: on a link this short within
 * about 3 s (the server's minimum peer timeout of 2 s after the last acknowledged ping,
 * docs/server.md), printed here; how long is ENet's decision from the round-trip times it
 * measured, so it grows on a loaded machine, up to the 30 s maximum the server sets.
 *
 * The checks are in server time (the events' ticks, the CSV's render time), so a test
 * process that runs late does not move them; every wait only guards against a hang.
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

#define DATA CRANE_SOURCE_DIR "/tests/integration/data/"
#define MAX_EV 256
#define TICK_HZ 120.0           /* quick-lift.json has the default dt, 1/120 s */
#define WAIT_S 30.0             /* generous: only guards against a hang */
#define PEER_TIMEOUT_MAX_S 30.0 /* enet_peer_timeout(peer, 32, 2000, 30000), sv_net.c */

typedef it_fixture fixture;

static int setup(void **state)
{
    *state = it_fixture_create(sizeof(fixture), "reconnect", DATA "quick-lift.json");
    return *state ? 0 : -1;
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
    /* The viewers are stopped by the test; --duration only caps a run that hangs. */
    const char *const viewer[] = {"--duration", "120", "--rate", "20", NULL};
    pid_t pv[2];
    const char *vnames[2] = {"observer", "instructor"};
    const char *vcodes[2] = {obs, ins};
    for (int i = 0; i < 2; i++) {
        pv[i] = it_client_join(&f->ps, f->srv.port, vcodes[i], vnames[i], f->dir, viewer, WAIT_S);
        assert_int_gt(pv[i], 0);
    }

    /* 3.5 s into the quick lift the crane slews at full ramp. */
    const char *const lift[] = {"--script", DATA "quick-lift.script", "--duration", "120", NULL};
    pid_t p1 = it_client_join(&f->ps, f->srv.port, op, "first", f->dir, lift, WAIT_S);
    assert_int_gt(p1, 0);
    it_sleep(3.5);
    double t_leave = it_now();
    it_term(p1);
    assert_int_equal(it_wait(&f->ps, p1, WAIT_S), 0);

    /* Everyone hears of it. */
    for (int i = 0; i < 2; i++) {
        it_client_file(path, sizeof path, f->dir, vnames[i], "jsonl");
        it_assert_file_wait_for(path, "\"operator_lost\"", WAIT_S);
    }
    double lost_after = it_now() - t_leave;
    it_sleep(3.0); /* the crane brakes to rest (checked below, in server time) */
    const char *const resume[] = {"--script", DATA "resume.script", "--duration", "120", NULL};
    pid_t p2 = it_client_start(&f->ps, f->srv.port, op, "second", f->dir, resume);
    assert_int_equal(it_wait(&f->ps, p2, 4 * WAIT_S), 0);
    it_sleep(0.5);
    for (int i = 0; i < 2; i++) {
        it_term(pv[i]);
        assert_int_equal(it_wait(&f->ps, pv[i], WAIT_S), 0);
    }

    static it_event ev[MAX_EV];
    double t_lost = 0, t_back = 0; /* server time of the loss and of the second join */
    for (int i = 0; i < 2; i++) {
        it_client_file(path, sizeof path, f->dir, vnames[i], "jsonl");
        int n = it_read_events(path, ev, MAX_EV);
        assert_cmp(n, >, 0);
        int j1 = find(ev, n, 0, "role_joined", "first");
        assert_cmp(j1, >=, 0);
        int lost = find(ev, n, j1, "operator_lost", "TC1");
        assert_cmp(lost, >, j1);
        int j2 = find(ev, n, lost, "role_joined", "second");
        assert_cmp(j2, >, lost);
        t_lost = ev[lost].tick / TICK_HZ;
        t_back = ev[j2].tick / TICK_HZ;
    }

    /* The observer's slew angle at server times (its CSV's render time, column t): moving
     * in the second before the server lost the operator, at rest in the second before the
     * second one joined (the 3 s the test waits in between are at least 3 s of server time
     * as well), moving again after. */
    it_csv c;
    it_client_file(path, sizeof path, f->dir, "observer", "csv");
    assert_int_equal(it_csv_read(path, &c), 0);
    int tcol = it_csv_col(&c, "t"), slew = it_csv_col(&c, "TC1.slew");
    assert_cmp(tcol, >=, 0);
    assert_cmp(slew, >=, 0);
    double at_leave = it_csv_interp(&c, tcol, t_lost - 0.3, slew);
    double before = it_csv_interp(&c, tcol, t_lost - 0.8, slew);
    double rest0 = it_csv_interp(&c, tcol, t_back - 1.0, slew);
    double rest1 = it_csv_interp(&c, tcol, t_back - 0.05, slew);
    double end = it_csv_at(&c, c.n_rows - 1, slew);
    it_csv_free(&c);
    fprintf(stderr,
            "slew %.4f -> %.4f rad while leaving, braked at %.4f (%.5f rad in the last second), "
            "%.4f after the return; operator_lost at server time %.2f s, the return at %.2f s; "
            "seen %.2f s after the stop request (not checked)\n",
            before, at_leave, rest1, rest1 - rest0, end, t_lost, t_back, lost_after);
    assert_cmp(fabs(at_leave - before), >, 1e-3);
    assert_cmp(fabs(rest1 - rest0), <, 1e-4);
    assert_cmp(fabs(end - rest1), >, 0.02);
    assert_int_equal(it_server_stop(&f->ps, &f->srv, 10.0), 0);
}

/* The operator's process is killed: no disconnect reaches the server. The deadman brakes
 * the crane after 250 ms (`deadman` event); ENet's timeout on the dead peer then frees the
 * seat and tells everyone (`operator_lost`). With ENet's default minimum of 5 s and its
 * 500 ms ping this took 8.5 s on loopback; the server's 2 s minimum (sv_net.c) makes it
 * ping interval (1 s) + 2 s + the retransmissions, about 3 s on an idle machine (printed).
 * Checked, in the events' server time: the deadman comes first, and the loss follows it
 * within the server's 30 s maximum (+ the 1 s ping interval). */
static void an_operator_whose_process_dies_is_braked_then_reported_lost(void **state)
{
    fixture *f = *state;
    const char *op = it_server_code(&f->srv, "operator", "TC1");
    const char *obs = it_server_code(&f->srv, "observer", NULL);
    char path[512];
    const char *const viewer[] = {"--duration", "120", NULL};
    pid_t pv = it_client_join(&f->ps, f->srv.port, obs, "observer", f->dir, viewer, WAIT_S);
    assert_int_gt(pv, 0);
    const char *const lift[] = {"--script", DATA "quick-lift.script", "--duration", "120", NULL};
    pid_t p1 = it_client_join(&f->ps, f->srv.port, op, "doomed", f->dir, lift, WAIT_S);
    assert_int_gt(p1, 0);
    it_sleep(2.0);
    double t_kill = it_now();
    it_kill(p1);
    it_wait(&f->ps, p1, WAIT_S); /* reaped; its status is the signal's */
    it_client_file(path, sizeof path, f->dir, "observer", "jsonl");
    it_assert_file_wait_for(path, "\"deadman\"", WAIT_S);
    double deadman_after = it_now() - t_kill;
    it_assert_file_wait_for(path, "\"operator_lost\"", PEER_TIMEOUT_MAX_S + WAIT_S);
    double lost_after = it_now() - t_kill;
    it_term(pv);
    assert_int_equal(it_wait(&f->ps, pv, WAIT_S), 0);

    static it_event ev[MAX_EV];
    int n = it_read_events(path, ev, MAX_EV);
    assert_cmp(n, >, 0);
    int joined = find(ev, n, 0, "role_joined", "doomed");
    assert_cmp(joined, >=, 0);
    int dead = find(ev, n, joined, "deadman", "TC1");
    assert_cmp(dead, >, joined);
    int lost = find(ev, n, dead, "operator_lost", "TC1");
    assert_cmp(lost, >, dead);
    assert_int_equal(find(ev, n, joined, "operator_lost", "TC1"), lost); /* not before */
    /* From the last deadman before the loss (a client that ran late before the kill may
     * have had one already), which came after its last input. */
    for (int k = dead + 1; k < lost; k++)
        if (strcmp(ev[k].type, "deadman") == 0 && strcmp(ev[k].a, "TC1") == 0)
            dead = k;
    double gap = (ev[lost].tick - ev[dead].tick) / TICK_HZ;
    fprintf(stderr,
            "killed operator: deadman seen %.2f s, operator_lost %.2f s after SIGKILL (not "
            "checked); in server time the loss came %.2f s after the deadman\n",
            deadman_after, lost_after, gap);
    assert_cmp(gap, <=, PEER_TIMEOUT_MAX_S + 1.0);
    assert_int_equal(it_server_stop(&f->ps, &f->srv, 10.0), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(
            an_operator_who_leaves_mid_lift_brakes_the_crane_and_can_come_back, setup,
            it_fixture_teardown),
        cmocka_unit_test_setup_teardown(an_operator_whose_process_dies_is_braked_then_reported_lost,
                                        setup, it_fixture_teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
