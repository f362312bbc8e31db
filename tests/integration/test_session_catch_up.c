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
 * The session's recording is then hosted as a replay: after each seek (forwards past the
 * STOP, backwards to between the HOIST and the STOP, back to the start), a viewer joining
 * learns the signal in force at the step sought, as the recorded events up to it leave
 * it, not the newest signal the replay happened to play.
 *
 * The references are the scripts' own: the signal person's script gives STOP last, the
 * operator's sets the bundle on pad_set and the crate is never touched; the ticks of the
 * HOIST and the STOP are read from the live server's log.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"
#include "client.h"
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

/* The tick of the server log's line for the (first) signal `name` from ground, or 0. */
static uint32_t signal_tick_in_log(const char *path, const char *name)
{
    char *text = it_read_file(path, NULL);
    assert_non_null(text);
    char needle[64];
    snprintf(needle, sizeof needle, " signal a=ground b=%s", name);
    uint32_t tick = 0;
    char *hit = strstr(text, needle);
    if (hit) {
        char *line = hit;
        while (line > text && line[-1] != '\n')
            line--;
        unsigned t = 0;
        if (sscanf(line, "session %*u tick %u", &t) == 1)
            tick = t;
    }
    free(text);
    return tick;
}

/* A viewer that joins the replay now: its CATCH_UP's signal (-1 for none) and signaller. */
static int replay_viewer_signal(const it_server *srv, char *signaller, size_t n)
{
    cl_config cfg = {.host = "127.0.0.1",
                     .port = srv->port,
                     .code = it_server_code(srv, "observer", NULL),
                     .name = "late",
                     .time_scale = 4};
    cl_client *cl = NULL;
    char err[256];
    assert_int_equal(cl_client_create(&cfg, &cl, err, sizeof err), 0);
    double deadline = it_now() + WAIT_S;
    while (!cl_client_catch_up(cl) && cl_client_state(cl) != CL_STATE_CLOSED &&
           it_now() < deadline)
        cl_client_service(cl, 10);
    const msg_catch_up *cu = cl_client_catch_up(cl);
    assert_non_null(cu);
    int sig = cu->flags & PROTO_CU_SIGNAL ? cu->signal : -1;
    snprintf(signaller, n, "%s", cu->flags & PROTO_CU_SIGNAL ? cu->signaller : "");
    cl_client_destroy(cl);
    return sig;
}

static void seek_to(cl_client *ins, uint64_t step)
{
    msg_instructor m = {.cmd = ICMD_SEEK,
                        .arg = step,
                        .crane = -1,
                        .session_id = cl_client_welcome(ins)->session_id};
    assert_int_equal(cl_client_send_instructor(ins, &m), 0);
    double deadline = it_now() + WAIT_S;
    const msg_replay_status *st = NULL;
    while (it_now() < deadline) {
        cl_client_service(ins, 10);
        st = cl_client_replay_status(ins, NULL);
        if (st && st->step == step)
            break;
    }
    assert_non_null(st);
    assert_int_equal(st->step, step);
}

static void the_replay_tells_a_late_viewer_the_signal_at_the_step_sought(const char *data,
                                                                         uint32_t hoist,
                                                                         uint32_t stop)
{
    char dir[400], rec[600];
    snprintf(dir, sizeof dir, "%s/recordings", data);
    assert_int_equal(it_find_file(dir, ".crec", rec, sizeof rec), 0);
    it_fixture f;
    const char *args[] = {"--replay", rec, "--time-scale", "4", "--no-record", NULL};
    assert_int_equal(it_fixture_start(&f, "catchup-replay", args), 0);
    cl_config cfg = {.host = "127.0.0.1",
                     .port = f.srv.port,
                     .code = it_server_code(&f.srv, "instructor", NULL),
                     .name = "instructor",
                     .time_scale = 4};
    cl_client *ins = NULL;
    char err[256], who[64];
    assert_int_equal(cl_client_create(&cfg, &ins, err, sizeof err), 0);
    double deadline = it_now() + WAIT_S;
    while (cl_client_state(ins) == CL_STATE_CONNECTING && it_now() < deadline)
        cl_client_service(ins, 10);
    assert_int_equal(cl_client_state(ins), CL_STATE_JOINED);

    /* Forwards past the STOP without playing: the STOP is in force. */
    seek_to(ins, stop + 60);
    assert_int_equal(replay_viewer_signal(&f.srv, who, sizeof who), SIG_STOP);
    assert_string_equal(who, "ground");
    /* Backwards to between the two: the HOIST, not the STOP seen last. */
    seek_to(ins, (hoist + stop) / 2);
    assert_int_equal(replay_viewer_signal(&f.srv, who, sizeof who), SIG_HOIST);
    assert_string_equal(who, "ground");
    /* Before the HOIST: none. */
    seek_to(ins, hoist > 1 ? hoist - 1 : 0);
    assert_int_equal(replay_viewer_signal(&f.srv, who, sizeof who), -1);
    cl_client_destroy(ins);
    it_fixture_stop(&f);
}

static void a_late_viewer_sees_the_signal_in_force_and_the_targets_done(void **state)
{
    (void)state;
    it_fixture f;
    char data[300];
    assert_int_equal(it_tmpdir(data, sizeof data, "catchup-data"), 0);
    const char *args[] = {"--scenario", SCENARIO, "--time-scale", "4", "--data-dir", data, NULL};
    assert_int_equal(it_fixture_start(&f, "catchup", args), 0);
    const char *op = it_server_code(&f.srv, "operator", "TC1");
    const char *sig = it_server_code(&f.srv, "signal", NULL);
    const char *obs = it_server_code(&f.srv, "observer", NULL);
    assert_non_null(op);
    assert_non_null(sig);
    assert_non_null(obs);

    /* Before anything happened: no signal, nothing done. */
    char *early = observe(&f, obs, "early");
    assert_contains(early, "no signal; targets done: none (0 of 2)");
    assert_not_contains(early, "task complete");
    free(early);

    /* The lift: HOIST at 1 s, STOP at 17 s (the levers are at neutral from 15 s). */
    char sp[512];
    snprintf(sp, sizeof sp, "%s/ground.script", f.dir);
    assert_int_equal(it_write_file(sp, "1 signal HOIST\n17 signal STOP\n60 end\n"), 0);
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
    assert_contains(late, "(answered)");
    assert_contains(late, "targets done: pad_set (1 of 2)");
    assert_not_contains(late, "task complete");
    free(late);
    char gerr[512];
    it_client_file(gerr, sizeof gerr, f.dir, "ground", "err");
    it_assert_alive(ground, "the ground signal person's bot", gerr);
    uint32_t hoist = signal_tick_in_log(f.srv.err_path, "HOIST");
    uint32_t stop = signal_tick_in_log(f.srv.err_path, "STOP");
    assert_int_gt(hoist, 0);
    assert_int_gt(stop, hoist + 2);
    assert_int_equal(it_server_stop(&f.ps, &f.srv, WAIT_S), 0); /* the recording closes */
    it_fixture_stop(&f);
    the_replay_tells_a_late_viewer_the_signal_at_the_step_sought(data, hoist, stop);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(a_late_viewer_sees_the_signal_in_force_and_the_targets_done),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
