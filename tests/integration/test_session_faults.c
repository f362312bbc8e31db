/*
 * test_session_faults.c: an instructor's fault is hidden from the crew unless announced
 * (issue 18). A detection exercise must not tell the trainee: a hidden fault's event goes
 * to the instructors only, an announced one to everyone, and the recording has both.
 *
 * The real crane-server runs the quick lift, recording. The operator and a signal person
 * are headless clients that stay at rest; the instructor's headless script fails the LMI
 * (hidden, the default) and then jams the slew drive, announced. The operator's and the
 * signal person's event files have the slew jam and not the LMI failure; the instructor's
 * has both; crane-sim --replay of the recording has both.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"
#include "harness.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SCENARIO CRANE_SOURCE_DIR "/tests/integration/data/quick-lift.json"
#define WAIT_S 30.0 /* generous: only guards against a hang */
#define MAX_EV 512

static int count_events(const char *path, const char *type, const char *b)
{
    static it_event ev[MAX_EV];
    int n = it_read_events(path, ev, MAX_EV);
    assert_int_ge(n, 0);
    int k = 0;
    for (int i = 0; i < n; i++)
        if (strcmp(ev[i].type, type) == 0 && (!b || strcmp(ev[i].b, b) == 0))
            k++;
    return k;
}

static void a_hidden_fault_reaches_only_the_instructor_and_an_announced_one_everyone(void **state)
{
    (void)state;
    it_fixture f;
    char data[300];
    assert_int_equal(it_tmpdir(data, sizeof data, "faults-data"), 0);
    const char *args[] = {"--scenario", SCENARIO, "--data-dir", data, NULL};
    assert_int_equal(it_fixture_start(&f, "faults", args), 0);
    const char *op = it_server_code(&f.srv, "operator", "TC1");
    const char *sig = it_server_code(&f.srv, "signal", NULL);
    const char *ins = it_server_code(&f.srv, "instructor", NULL);
    assert_non_null(op);
    assert_non_null(sig);
    assert_non_null(ins);

    const char *stay[] = {"--rate", "10", NULL};
    pid_t oper = it_client_start(&f.ps, f.srv.port, op, "operator", f.dir, stay);
    pid_t ground = it_client_start(&f.ps, f.srv.port, sig, "ground", f.dir, stay);
    assert_int_gt(oper, 0);
    assert_int_gt(ground, 0);
    char oev[512], gev[512], iev[512], ierr[512];
    it_client_file(oev, sizeof oev, f.dir, "operator", "jsonl");
    it_client_file(gev, sizeof gev, f.dir, "ground", "jsonl");
    it_client_file(iev, sizeof iev, f.dir, "instructor", "jsonl");
    it_client_file(ierr, sizeof ierr, f.dir, "instructor", "err");
    assert_int_equal(it_file_wait_for(oev, "role_joined", WAIT_S), 1);
    assert_int_equal(it_file_wait_for(gev, "role_joined", WAIT_S), 1);

    char sp[512];
    snprintf(sp, sizeof sp, "%s/instructor.script", f.dir);
    assert_int_equal(
        it_write_file(sp, "0.5 fault TC1 lmi_fail\n1 fault TC1 slew_jam announced\n1.5 end\n"), 0);
    const char *iargs[] = {"--script", sp, NULL};
    pid_t instr = it_client_start(&f.ps, f.srv.port, ins, "instructor", f.dir, iargs);
    assert_int_gt(instr, 0);
    assert_int_equal(it_wait(&f.ps, instr, WAIT_S), 0);

    /* The announced one comes after the hidden one: once the crew has it, the hidden one
     * would have come before it. */
    assert_int_equal(it_file_wait_for(oev, "slew_jam", WAIT_S), 1);
    assert_int_equal(it_file_wait_for(gev, "slew_jam", WAIT_S), 1);
    assert_int_equal(it_file_wait_for(f.srv.err_path, "fault a=TC1 b=slew_jam", WAIT_S), 1);
    assert_int_equal(count_events(oev, "fault", "lmi_fail"), 0);
    assert_int_equal(count_events(gev, "fault", "lmi_fail"), 0);
    assert_int_equal(count_events(oev, "fault", "slew_jam"), 1);
    assert_int_equal(count_events(gev, "fault", "slew_jam"), 1);
    assert_int_equal(count_events(iev, "fault", "lmi_fail"), 1);
    assert_int_equal(count_events(iev, "fault", "slew_jam"), 1);
    /* The server logged the hidden one as it logs every event. */
    assert_int_equal(it_file_wait_for(f.srv.err_path, "fault a=TC1 b=lmi_fail", 1), 1);

    /* The recording has both: crane-sim's replay writes its events. */
    it_term(oper);
    it_term(ground);
    assert_int_equal(it_wait(&f.ps, oper, WAIT_S), 0);
    assert_int_equal(it_wait(&f.ps, ground, WAIT_S), 0);
    assert_int_equal(it_server_stop(&f.ps, &f.srv, 15), 0);
    char rev[512];
    snprintf(rev, sizeof rev, "%s/replay.jsonl", f.dir);
    assert_int_equal(it_replay_events(&f.ps, data, rev), 0);
    assert_int_equal(count_events(rev, "fault", "lmi_fail"), 1);
    assert_int_equal(count_events(rev, "fault", "slew_jam"), 1);
    it_fixture_stop(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(a_hidden_fault_reaches_only_the_instructor_and_an_announced_one_everyone),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
