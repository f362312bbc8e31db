/*
 * test_session_horn.c: the operator's horn is heard by the whole crew (issue 18). The horn
 * is the switch bit SIM_SW_HORN, held while the key is down; each change is a `horn` event
 * (56) to every client, and it is recorded and replayed like the other switches.
 *
 * The real crane-server runs the quick lift four times faster than real time, recording.
 * Two signal persons (ground and roof) are headless clients; the operator's headless script
 * sounds the horn from 1 s to 2 s. Both signal persons get `horn` from TC1, on and then off,
 * and no `switched` event for it; crane-sim --replay of the recording has the same two.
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

/* The horn events of a JSON-lines file as "on off ..." into out; returns how many, and
 * counts the `switched` events that name the horn in *switched. */
static int horn_events(const char *path, char *out, size_t n, int *switched)
{
    static it_event ev[MAX_EV];
    int k = it_read_events(path, ev, MAX_EV);
    assert_int_ge(k, 0);
    int horns = 0;
    out[0] = '\0';
    *switched = 0;
    for (int i = 0; i < k; i++) {
        if (strcmp(ev[i].type, "switched") == 0 && strstr(ev[i].b, "horn"))
            (*switched)++;
        if (strcmp(ev[i].type, "horn") != 0)
            continue;
        assert_string_equal(ev[i].a, "TC1");
        size_t l = strlen(out);
        snprintf(out + l, n - l, "%s%s", l ? " " : "", ev[i].b);
        horns++;
    }
    return horns;
}

static void the_signal_persons_hear_the_operators_horn(void **state)
{
    (void)state;
    it_fixture f;
    char data[300];
    assert_int_equal(it_tmpdir(data, sizeof data, "horn-data"), 0);
    const char *args[] = {"--scenario", SCENARIO, "--time-scale", "4", "--data-dir", data, NULL};
    assert_int_equal(it_fixture_start(&f, "horn", args), 0);
    const char *op = it_server_code(&f.srv, "operator", "TC1");
    const char *sig = it_server_code(&f.srv, "signal", NULL);
    assert_non_null(op);
    assert_non_null(sig);

    const char *stay[] = {"--time-scale", "4", "--rate", "10", NULL};
    const char *names[2] = {"ground", "roof"};
    pid_t sp[2];
    char ev[2][512];
    for (int i = 0; i < 2; i++) {
        sp[i] = it_client_start(&f.ps, f.srv.port, sig, names[i], f.dir, stay);
        assert_int_gt(sp[i], 0);
        it_client_file(ev[i], sizeof ev[i], f.dir, names[i], "jsonl");
        assert_int_equal(it_file_wait_for(ev[i], "role_joined", WAIT_S), 1);
    }
    char script[512];
    snprintf(script, sizeof script, "%s/operator.script", f.dir);
    assert_int_equal(it_write_file(script, "1 switch TC1 horn on\n2 switch TC1 horn off\n3 end\n"),
                     0);
    const char *oargs[] = {"--time-scale", "4", "--script", script, NULL};
    pid_t oper = it_client_start(&f.ps, f.srv.port, op, "operator", f.dir, oargs);
    assert_int_gt(oper, 0);
    assert_int_equal(it_wait(&f.ps, oper, WAIT_S), 0);
    assert_int_equal(it_file_wait_for(f.srv.err_path, "horn a=TC1 b=off", WAIT_S), 1);

    char got[64];
    int switched = 0;
    for (int i = 0; i < 2; i++) {
        assert_int_equal(it_file_wait_for(ev[i], "\"off\"", WAIT_S), 1);
        assert_int_equal(horn_events(ev[i], got, sizeof got, &switched), 2);
        assert_string_equal(got, "on off");
        assert_int_equal(switched, 0);
        it_term(sp[i]);
        assert_int_equal(it_wait(&f.ps, sp[i], WAIT_S), 0);
    }

    /* Recorded: the offline replay of the recording has the same horn events. */
    assert_int_equal(it_server_stop(&f.ps, &f.srv, 15), 0);
    char rev[512];
    snprintf(rev, sizeof rev, "%s/replay.jsonl", f.dir);
    assert_int_equal(it_replay_events(&f.ps, data, rev), 0);
    assert_int_equal(horn_events(rev, got, sizeof got, &switched), 2);
    assert_string_equal(got, "on off");
    it_fixture_stop(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(the_signal_persons_hear_the_operators_horn),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
