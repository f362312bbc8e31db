/*
 * test_session_catch_up.c: a client that joins a session late learns what it missed
 * (issue 18): the hand signal in force, whether the crane answered it, and which targets
 * are done, from the CATCH_UP the server sends right after the welcome
 * (docs/protocol.md 4.18).
 *
 * The real crane-server runs two-lifts.json (the quick lift plus a crate on the ground
 * that nobody lifts) four times faster than real time. A first observer joins before
 * anything happened; then the operator flies the quick lift and the signal person signals
 * HOIST and, two seconds after the levers came back to neutral, STOP. Once the server has
 * logged the bundle set on its pad and the STOP, a second observer joins: its headless
 * client's output names the STOP, from the signal person, answered (the crane stood still
 * when it was given), and the bundle's target done, one of two, the task not complete.
 *
 * The references are the scripts' own: the signal person's script gives STOP last, the
 * operator's sets the bundle on pad_set and the crate is never touched.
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

#define SCENARIO CRANE_SOURCE_DIR "/tests/integration/data/two-lifts.json"
#define SCRIPT CRANE_SOURCE_DIR "/tests/integration/data/quick-lift.script"
#define WAIT_S 60.0 /* generous: only guards against a hang */

/* The catch-up line of a headless client's stderr (malloc'd), or NULL. */
static char *catch_up_line(const char *dir, const char *name)
{
    char path[512];
    it_client_file(path, sizeof path, dir, name, "err");
    if (!it_file_wait_for(path, "catch-up at tick", 10))
        return NULL;
    char *text = it_read_file(path, NULL);
    char *p = text ? strstr(text, "catch-up at tick") : NULL;
    char *line = NULL;
    if (p) {
        size_t n = strcspn(p, "\n");
        line = malloc(n + 1);
        memcpy(line, p, n);
        line[n] = '\0';
    }
    free(text);
    return line;
}

/* Runs an observer for a moment (2 s of session time) and returns its catch-up line. */
static char *observe(it_fixture *f, const char *code, const char *name)
{
    const char *args[] = {"--time-scale", "4", "--duration", "2", NULL};
    pid_t p = it_client_start(&f->ps, f->srv.port, code, name, f->dir, args);
    assert_int_gt(p, 0);
    assert_int_equal(it_wait(&f->ps, p, WAIT_S), 0);
    char *line = catch_up_line(f->dir, name);
    assert_non_null(line);
    printf("%s: %s\n", name, line);
    return line;
}

static void a_late_viewer_sees_the_signal_in_force_and_the_targets_done(void **state)
{
    (void)state;
    it_fixture f;
    const char *args[] = {"--scenario", SCENARIO, "--time-scale", "4", "--no-record", NULL};
    assert_int_equal(it_fixture_start(&f, "catchup", args), 0);
    const char *op = it_server_code(&f.srv, "operator", "TC1");
    const char *sig = it_server_code(&f.srv, "signal", NULL);
    const char *obs = it_server_code(&f.srv, "observer", NULL);
    assert_non_null(op);
    assert_non_null(sig);
    assert_non_null(obs);

    /* Before anything happened: no signal, nothing done. */
    char *early = observe(&f, obs, "early");
    assert_non_null(strstr(early, "no signal; targets done: none (0 of 2)"));
    assert_null(strstr(early, "task complete"));
    free(early);

    /* The lift: HOIST at 1 s, STOP at 17 s (the levers are at neutral from 15 s). */
    char sp[512];
    snprintf(sp, sizeof sp, "%s/ground.script", f.dir);
    FILE *s = fopen(sp, "w");
    assert_non_null(s);
    fputs("1 signal HOIST\n17 signal STOP\n60 end\n", s);
    assert_int_equal(fclose(s), 0);
    const char *oargs[] = {"--time-scale", "4", "--script", SCRIPT, NULL};
    const char *sargs[] = {"--time-scale", "4", "--script", sp, NULL};
    assert_int_gt(it_client_start(&f.ps, f.srv.port, op, "operator", f.dir, oargs), 0);
    pid_t ground = it_client_start(&f.ps, f.srv.port, sig, "ground", f.dir, sargs);
    assert_int_gt(ground, 0);
    assert_int_equal(it_file_wait_for(f.srv.err_path, "complete a=bundle b=pad_set", WAIT_S), 1);
    assert_int_equal(it_file_wait_for(f.srv.err_path, "signal a=ground b=STOP", WAIT_S), 1);

    /* The late viewer: the STOP, answered, and the bundle's target done, one of two. */
    char *late = observe(&f, obs, "late");
    unsigned at = 0, given = 0;
    assert_int_equal(
        sscanf(late, "catch-up at tick %u: signal STOP from ground at tick %u", &at, &given), 2);
    assert_int_gt(given, 0);
    assert_int_ge(at, given);
    assert_non_null(strstr(late, "(answered)"));
    assert_non_null(strstr(late, "targets done: pad_set (1 of 2)"));
    assert_null(strstr(late, "task complete"));
    free(late);
    assert_true(it_alive(ground));
    it_fixture_stop(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(a_late_viewer_sees_the_signal_in_force_and_the_targets_done),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
