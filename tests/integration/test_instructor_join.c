/*
 * test_instructor_join.c: an instructor watches any session. Two sessions on one server;
 * the instructor of the first gets the session list, joins the second with ICMD_JOIN,
 * and from then on has the second session's scenario, roster and snapshots.
 *
 * The two sessions differ where a stale state would show: the quick lift has 5 ropes and
 * its hook 20 m out, the gantry 3 ropes and its traverse at x = 0; and the second session
 * is paused early (by its own instructor), so its tick stands still while the first one's
 * goes on. A snapshot of the first session kept across the switch is then newer than
 * every snapshot of the second, and a client that kept it would show it for ever (and drop
 * the new session's snapshots as old). The test therefore checks the very first state the
 * client has after the second session's welcome, not one it waited for.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "client.h"
#include "harness.h"

#include "../support/asserts.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define QUICK CRANE_SOURCE_DIR "/tests/integration/data/quick-lift.json"
#define GANTRY CRANE_SOURCE_DIR "/scenarios/s2-gantry-travel.json"

/* Services the client until pred holds (1) or timeout_s passes (0, with what it lacked). */
static int service_for(cl_client *cl, double timeout_s, int (*pred)(cl_client *), const char *what)
{
    double deadline = it_now() + timeout_s;
    while (it_now() < deadline) {
        cl_client_service(cl, 5);
        if (pred(cl))
            return 1;
    }
    const cl_welcome *w = cl_client_welcome(cl);
    const proto_state *st = cl_client_latest(cl);
    print_error("after %.1f s still not %s: state %s, session %u, roster %d, latest %s (tick %u, "
                "paused %d)\n",
                timeout_s, what, cl_state_name(cl_client_state(cl)),
                w ? (unsigned)w->session_id : 0, (int)cl_client_roster(cl, NULL)->n,
                st ? "yes" : "none", st ? (unsigned)st->tick : 0, st ? st->paused : 0);
    return 0;
}

static int joined_with_roster(cl_client *cl)
{
    return cl_client_state(cl) == CL_STATE_JOINED && cl_client_roster(cl, NULL)->n >= 1 &&
           cl_client_latest(cl) != NULL;
}

static int sees_paused(cl_client *cl)
{
    const proto_state *st = cl_client_latest(cl);
    return st && st->paused;
}

static int has_two_sessions(cl_client *cl)
{
    return cl_client_sessions(cl, NULL)->n == 2;
}

/* The tick session 2 was paused at; session 1 must run well past it before the switch. */
static uint32_t paused_tick;

static int well_past_the_paused_tick(cl_client *cl)
{
    const proto_state *st = cl_client_latest(cl);
    return st && st->tick > paused_tick + 60; /* 0.5 s of session 1 at 120 steps/s */
}

static const char *seat_code(const it_server *srv, uint32_t session, const char *role)
{
    for (int i = 0; i < srv->n_seats; i++)
        if (srv->seats[i].session == session && strcmp(srv->seats[i].role, role) == 0)
            return srv->seats[i].code;
    return NULL;
}

static cl_client *join(const it_server *srv, const char *code, const char *name)
{
    cl_client *cl = NULL;
    char e[256];
    cl_config cfg = {.host = "127.0.0.1", .port = srv->port, .code = code, .name = name};
    assert_non_null(code);
    int rc = cl_client_create(&cfg, &cl, e, sizeof e);
    if (rc != 0)
        print_error("%s: %s\n", name, e);
    assert_int_equal(rc, 0);
    assert_int_equal(service_for(cl, 10.0, joined_with_roster, "joined"), 1);
    return cl;
}

static void an_instructor_moves_to_another_session_and_follows_it(void **state)
{
    (void)state;
    it_procs ps;
    memset(&ps, 0, sizeof ps);
    it_server srv;
    char dir[256], err[512];
    assert_int_equal(it_tmpdir(dir, sizeof dir, "ijoin"), 0);
    snprintf(err, sizeof err, "%s/server.err", dir);
    const char *args[] = {"--scenario", QUICK, "--scenario", GANTRY, NULL};
    assert_int_equal(it_server_start(&ps, &srv, args, err, 15.0), 0);

    /* Session 2's own instructor pauses it: its tick stands still from now on. */
    cl_client *other = join(&srv, seat_code(&srv, 2, "instructor"), "instructor two");
    assert_int_equal(cl_client_welcome(other)->session_id, 2);
    msg_instructor m;
    memset(&m, 0, sizeof m);
    m.cmd = ICMD_PAUSE;
    m.session_id = 2;
    m.crane = -1;
    assert_int_equal(cl_client_send_instructor(other, &m), 0);
    assert_int_equal(service_for(other, 5.0, sees_paused, "paused"), 1);
    paused_tick = cl_client_latest(other)->tick;
    cl_client_destroy(other);

    cl_client *cl = join(&srv, seat_code(&srv, 1, "instructor"), "instructor");
    assert_int_equal(cl_client_welcome(cl)->session_id, 1);
    const scenario *s1 = cl_client_scenario(cl);
    assert_int_equal(s1->n_cranes, 1);
    assert_string_equal(s1->cranes[0].id, "TC1");
    assert_int_equal(cl_client_roster(cl, NULL)->c[0].role, ROLE_INSTRUCTOR);
    assert_int_equal(service_for(cl, 5.0, well_past_the_paused_tick, "past session 2's tick"), 1);
    /* What a stale state would look like: session 1's, newer than anything of session 2. */
    const proto_state old = *cl_client_latest(cl);
    const int old_ropes = s1->n_ropes;
    const double old_hook_x = s1->bodies[0].position.x;
    assert_int_equal(old.n_ropes, old_ropes);
    assert_int_equal(old.paused, 0);

    /* The live sessions, as the instructor's HUD lists them. */
    assert_int_equal(cl_client_request_list(cl), 0);
    assert_int_equal(service_for(cl, 5.0, has_two_sessions, "listing two sessions"), 1);
    const msg_session_list *sl = cl_client_sessions(cl, NULL);
    assert_int_equal(sl->s[1].session_id, 2);
    assert_contains(sl->s[1].scenario, "Gantry");
    assert_int_equal(sl->s[1].paused, 1);
    assert_int_equal(sl->s[1].tick, paused_tick);
    assert_int_equal(sl->s[0].paused, 0);

    memset(&m, 0, sizeof m);
    m.cmd = ICMD_JOIN;
    m.session_id = 2;
    m.crane = -1;
    assert_int_equal(cl_client_send_instructor(cl, &m), 0);
    /* The first state the client holds once the new session's welcome is in. */
    proto_state first;
    memset(&first, 0, sizeof first);
    int have_first = 0;
    double deadline = it_now() + 10.0;
    while (!have_first && it_now() < deadline) {
        cl_client_service(cl, 1);
        if (cl_client_welcome(cl)->session_id != 2)
            continue;
        const proto_state *st = cl_client_latest(cl);
        if (st) {
            first = *st;
            have_first = 1;
        }
    }
    assert_int_equal(cl_client_state(cl), CL_STATE_JOINED);
    assert_int_equal(cl_client_welcome(cl)->session_id, 2);
    assert_int_equal(have_first, 1);

    const scenario *s = cl_client_scenario(cl);
    printf("instructor now in session %u: scenario '%s', crane %s; first state: tick %u (session "
           "1 was at %u), %d ropes, body 0 at x %.3f m, paused %d\n",
           (unsigned)cl_client_welcome(cl)->session_id, s->name, s->cranes[0].id,
           (unsigned)first.tick, (unsigned)old.tick, first.n_ropes, first.body[0].x[0] / 1000.0,
           first.paused);
    assert_contains(s->name, "Gantry");
    assert_string_equal(s->cranes[0].id, "G");
    assert_int_equal(cl_client_welcome(cl)->tick, paused_tick);
    /* The two sessions can be told apart by these, so the checks below mean something. */
    assert_int_not_equal(s->n_ropes, old_ropes);
    if (fabs(old_hook_x - s->bodies[0].position.x) < 10.0) {
        print_error("body 0 starts at x %.3f m in session 1 and %.3f m in session 2\n", old_hook_x,
                    s->bodies[0].position.x);
        fail();
    }
    /* The first state is the new session's: its tick, its pause, its counts, its bodies. */
    assert_int_equal(first.tick, paused_tick);
    assert_int_equal(first.paused, 1);
    assert_int_equal(first.n_cranes, s->n_cranes);
    assert_int_equal(first.n_axes[0], s->cranes[0].n_axes);
    assert_int_equal(first.n_bodies, s->n_bodies);
    assert_int_equal(first.n_ropes, s->n_ropes);
    assert_near(first.body[0].x[0] / 1000.0, s->bodies[0].position.x, 1.0);
    assert_near(first.body[0].x[1] / 1000.0, s->bodies[0].position.y, 1.0);

    /* And it stays there: the snapshots that follow are the paused session's too. */
    assert_int_equal(service_for(cl, 5.0, joined_with_roster, "joined in session 2"), 1);
    cl_client_service(cl, 600);
    const proto_state *now = cl_client_latest(cl);
    assert_non_null(now);
    assert_int_equal(now->tick, paused_tick);
    assert_int_equal(now->n_ropes, s->n_ropes);
    assert_int_equal(cl_client_roster(cl, NULL)->c[0].role, ROLE_INSTRUCTOR);

    cl_client_destroy(cl);
    assert_int_equal(it_server_stop(&ps, &srv, 10.0), 0);
    it_procs_kill_all(&ps);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(an_instructor_moves_to_another_session_and_follows_it),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
