/*
 * test_instructor_join.c: an instructor watches any session. Two sessions on one server;
 * the instructor of the first gets the session list, joins the second with ICMD_JOIN,
 * and from then on has the second session's scenario, roster and snapshots.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "client.h"
#include "harness.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define QUICK CRANE_SOURCE_DIR "/tests/integration/data/quick-lift.json"
#define GANTRY CRANE_SOURCE_DIR "/scenarios/s2-gantry-travel.json"

static int service_for(cl_client *cl, double timeout_s, int (*pred)(cl_client *))
{
    double deadline = it_now() + timeout_s;
    while (it_now() < deadline) {
        cl_client_service(cl, 5);
        if (pred(cl))
            return 1;
    }
    return 0;
}

static int joined_with_roster(cl_client *cl)
{
    return cl_client_state(cl) == CL_STATE_JOINED && cl_client_roster(cl, NULL)->n >= 1 &&
           cl_client_latest(cl) != NULL;
}

static int has_two_sessions(cl_client *cl)
{
    return cl_client_sessions(cl, NULL)->n == 2;
}

static int in_session_2(cl_client *cl)
{
    const cl_welcome *w = cl_client_welcome(cl);
    const proto_state *st = cl_client_latest(cl);
    return cl_client_state(cl) == CL_STATE_JOINED && w && w->session_id == 2 && st &&
           cl_client_roster(cl, NULL)->n >= 1;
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

    cl_client *cl = NULL;
    char e[256];
    cl_config cfg = {.host = "127.0.0.1",
                     .port = srv.port,
                     .code = it_server_code(&srv, "instructor", NULL),
                     .name = "instructor"};
    assert_non_null(cfg.code);
    assert_int_equal(cl_client_create(&cfg, &cl, e, sizeof e), 0);
    assert_true(service_for(cl, 10.0, joined_with_roster));
    assert_int_equal(cl_client_welcome(cl)->session_id, 1);
    assert_int_equal(cl_client_scenario(cl)->n_cranes, 1);
    assert_string_equal(cl_client_scenario(cl)->cranes[0].id, "TC1");
    const msg_roster *r = cl_client_roster(cl, NULL);
    assert_int_equal(r->c[0].role, ROLE_INSTRUCTOR);

    /* The live sessions, as the instructor's HUD lists them. */
    assert_int_equal(cl_client_request_list(cl), 0);
    assert_true(service_for(cl, 5.0, has_two_sessions));
    const msg_session_list *sl = cl_client_sessions(cl, NULL);
    assert_int_equal(sl->s[1].session_id, 2);
    assert_non_null(strstr(sl->s[1].scenario, "Gantry"));

    msg_instructor m;
    memset(&m, 0, sizeof m);
    m.cmd = ICMD_JOIN;
    m.session_id = 2;
    m.crane = -1;
    assert_int_equal(cl_client_send_instructor(cl, &m), 0);
    assert_true(service_for(cl, 10.0, in_session_2));
    const scenario *s = cl_client_scenario(cl);
    printf("instructor now in session %u: scenario '%s', crane %s, %d snapshots in total\n",
           (unsigned)cl_client_welcome(cl)->session_id, s->name, s->cranes[0].id,
           (int)cl_client_stats(cl)->snapshots);
    assert_string_equal(s->cranes[0].id, "G");
    assert_int_equal(cl_client_latest(cl)->n_cranes, 1);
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
