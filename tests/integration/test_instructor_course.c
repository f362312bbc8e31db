/*
 * test_instructor_course.c: a course run the way a trainer runs one (issue 15), with the
 * real crane-server and real headless crane-clients on loopback.
 *
 * The server starts with only its scenario library (--scenarios) and an admin code. The
 * admin's headless client opens a session of s0-tower-lift.json from a script and prints
 * the new session's seat lines; a wrong admin code is refused as a wrong join code; the
 * session's own instructor and its operator cannot open a session. Then an operator sits at
 * the crane, a signal person signals HOIST, the instructor's script drops the signal channel
 * and makes the LMI read 25 % high (and sets wind, turbulence and a gust), and a second
 * signal person signals STOP: the operator never gets it, the signal person and the
 * instructor do. The operator's LMI reading goes up by the drift's factor. Last the admin
 * ends the session from the lobby and the operator is told.
 *
 * A second case takes a seat's code as far as it goes: an operator's (a hostile client's
 * raw bytes) and the instructor's commands to open and end sessions are refused and
 * counted, and a wrong admin code is charged to the join limiter like any wrong code.
 *
 * Reference values come from the drift's definition (the sensor reads (1 + 25/100) times
 * the load), not from the server's code.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"
#include "client.h"
#include "harness.h"
#include "sim.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_EV 512

/* Starts a headless client with --script DIR/NAME.script holding `script`; stdout to
 * DIR/NAME.out. */
static pid_t scripted(it_procs *ps, uint16_t port, const char *dir, const char *code,
                      const char *name, const char *text)
{
    char sp[512], bin[512], connect[64], ev[512], err[512], out[512];
    snprintf(sp, sizeof sp, "%s/%s.script", dir, name);
    assert_int_equal(it_write_file(sp, text), 0);
    it_bin(bin, sizeof bin, "crane-client");
    snprintf(connect, sizeof connect, "127.0.0.1:%u", (unsigned)port);
    it_client_file(ev, sizeof ev, dir, name, "jsonl");
    it_client_file(err, sizeof err, dir, name, "err");
    it_client_file(out, sizeof out, dir, name, "out");
    const char *argv[] = {bin,  "--headless", "--connect", connect,    "--code", code, "--name",
                          name, "--events",   ev,          "--script", sp,       NULL};
    return it_spawn(ps, argv, out, err);
}

static int count_events(const char *path, const char *type, const char *b)
{
    static it_event ev[MAX_EV];
    int n = it_read_events(path, ev, MAX_EV);
    int k = 0;
    for (int i = 0; i < n; i++)
        if (strcmp(ev[i].type, type) == 0 && (!b || strcmp(ev[i].b, b) == 0))
            k++;
    return k;
}

/* The code of a seat line "seat S ROLE CRANE CODE" in a file. */
static int seat_code(const char *path, const char *role, char *code, size_t n)
{
    char *text = it_read_file(path, NULL);
    if (!text)
        return -1;
    int found = -1;
    for (char *line = strtok(text, "\n"); line; line = strtok(NULL, "\n")) {
        unsigned s;
        char r[32], c[32], k[32];
        if (sscanf(line, "seat %u %31s %31s %31s", &s, r, c, k) == 4 && strcmp(r, role) == 0) {
            snprintf(code, n, "%s", k);
            found = (int)s;
            break;
        }
    }
    free(text);
    return found;
}

/* The mean of the operator CSV's TC1.capacity_pct over rows with mono_s in [t0, t1]. */
static double mean_capacity(const char *csv_path, double t0, double t1)
{
    it_csv c;
    if (it_csv_read(csv_path, &c) != 0)
        return NAN;
    int tc = it_csv_col(&c, "mono_s"), cc = it_csv_col(&c, "TC1.capacity_pct");
    double sum = 0;
    int n = 0;
    for (int r = 0; r < c.n_rows && tc >= 0 && cc >= 0; r++) {
        double t = it_csv_at(&c, r, tc);
        if (t >= t0 && t <= t1) {
            sum += it_csv_at(&c, r, cc);
            n++;
        }
    }
    it_csv_free(&c);
    return n ? sum / n : NAN;
}

static double last_mono(const char *csv_path)
{
    it_csv c;
    if (it_csv_read(csv_path, &c) != 0 || c.n_rows == 0)
        return NAN;
    double t = it_csv_at(&c, c.n_rows - 1, it_csv_col(&c, "mono_s"));
    it_csv_free(&c);
    return t;
}

static void a_course_is_opened_conditioned_faulted_and_ended_by_its_trainer(void **state)
{
    (void)state;
    it_fixture f;
    const char *args[] = {"--scenarios", CRANE_SOURCE_DIR "/scenarios",
                          "--codes",     "admin=ADMIN42",
                          "--no-record", NULL};
    assert_int_equal(it_fixture_start(&f, "course", args), 0);
    assert_int_equal(f.srv.n_seats, 0); /* nothing runs before the admin opens it */
    char path[512], opath[512];

    /* A wrong admin code is a wrong join code. */
    pid_t p = scripted(&f.ps, f.srv.port, f.dir, "ADMIN43", "guess", "0 end\n");
    assert_int_equal(it_wait(&f.ps, p, 20), 3 /* APP_EXIT_REJECTED */);
    it_client_file(path, sizeof path, f.dir, "guess", "err");
    assert_int_equal(it_file_wait_for(path, "rejected (bad_code)", 1), 1);

    /* The admin opens a session from the library; its seat lines come on stdout. */
    p = scripted(&f.ps, f.srv.port, f.dir, "ADMIN42", "admin",
                 "0 open s0-tower-lift.json\n0.5 end\n");
    assert_int_equal(it_wait(&f.ps, p, 20), 0);
    it_client_file(opath, sizeof opath, f.dir, "admin", "out");
    char op[32], sig[32], ins[32];
    assert_int_equal(seat_code(opath, "operator", op, sizeof op), 1);
    assert_int_equal(seat_code(opath, "signal", sig, sizeof sig), 1);
    assert_int_equal(seat_code(opath, "instructor", ins, sizeof ins), 1);
    assert_int_equal(it_file_wait_for(f.srv.err_path, "event 1 session_opened a=admin", 2), 1);

    /* Neither the session's instructor nor its operator can open one. */
    p = scripted(&f.ps, f.srv.port, f.dir, ins, "notadmin", "0 open s0-tower-lift.json\n0.5 end\n");
    assert_int_equal(it_wait(&f.ps, p, 20), 0);
    assert_int_equal(
        it_file_wait_for(f.srv.err_path, "'notadmin': open session refused: not the admin", 2), 1);

    /* The operator sits at the crane and stays at rest: its CSV has the LMI's reading. */
    const char *oargs[] = {"--rate", "20", NULL};
    pid_t oper = it_client_start(&f.ps, f.srv.port, op, "operator", f.dir, oargs);
    assert_int_gt(oper, 0);
    char oev[512], ocsv[512];
    it_client_file(oev, sizeof oev, f.dir, "operator", "jsonl");
    it_client_file(ocsv, sizeof ocsv, f.dir, "operator", "csv");
    assert_int_equal(it_file_wait_for(oev, "role_joined", 10), 1);

    /* A signal before the channel drops reaches the operator. */
    p = scripted(&f.ps, f.srv.port, f.dir, sig, "signal1", "0.2 signal HOIST\n0.6 end\n");
    assert_int_equal(it_wait(&f.ps, p, 20), 0);
    assert_int_equal(it_file_wait_for(oev, "\"HOIST\"", 5), 1);

    /* Let the LMI settle, then the instructor's conditions and faults. */
    it_sleep(1.5);
    double t_before = last_mono(ocsv);
    double before = mean_capacity(ocsv, t_before - 1.0, t_before);
    p = scripted(&f.ps, f.srv.port, f.dir, ins, "instructor",
                 "0 wind 6 90\n"
                 "0 turbulence 0.5 340.2 7\n"
                 "0 gust 3 0.5 2\n"
                 "0 fault all signal_drop announced\n"
                 "0 fault TC1 lmi_drift 25 announced\n"
                 "0.5 end\n");
    assert_int_equal(it_wait(&f.ps, p, 20), 0);
    assert_int_equal(it_file_wait_for(oev, "lmi_drift", 5), 1);
    it_client_file(path, sizeof path, f.dir, "instructor", "jsonl");
    assert_int_equal(count_events(path, "fault", "signal_drop"), 1);
    assert_int_equal(count_events(path, "fault", "lmi_drift"), 1);
    assert_int_equal(count_events(path, "gust", "turbulence"), 1);
    assert_int_equal(count_events(path, "gust", "gust"), 1);
    assert_int_equal(count_events(oev, "fault", "signal_drop"),
                     1); /* announced: every client is told */

    /* A signal after the drop: the signal person sees it go out, the operator never. */
    p = scripted(&f.ps, f.srv.port, f.dir, sig, "signal2", "0.2 signal STOP\n0.8 end\n");
    assert_int_equal(it_wait(&f.ps, p, 20), 0);
    it_client_file(path, sizeof path, f.dir, "signal2", "jsonl");
    assert_int_equal(count_events(path, "signal", "STOP"), 1);
    assert_int_equal(it_file_wait_for(f.srv.err_path, "signal a=signal2 b=STOP", 2), 1);

    /* The LMI's filter (0.5 s) settles within 3 s: the reading is (1 + 25 %) of the load. */
    it_sleep(3.0);
    double t_after = last_mono(ocsv);
    double after = mean_capacity(ocsv, t_after - 1.0, t_after);
    printf("LMI reading at rest %.3f %%, with a 25 %% drift %.3f %% (ratio %.4f)\n", before, after,
           after / before);
    assert_gt(before, 0.5);
    /* 0.1 % quantisation of each reading, over the mean of about 20 rows. */
    assert_near(after, 1.25 * before, 0.1 + 0.01 * before);

    /* The admin ends the session from the lobby; the operator is told and let go. */
    p = scripted(&f.ps, f.srv.port, f.dir, "ADMIN42", "admin2", "0 end_session 1\n0.5 end\n");
    assert_int_equal(it_wait(&f.ps, p, 20), 0);
    assert_int_equal(it_wait(&f.ps, oper, 10), 5 /* APP_EXIT_CLOSED */);
    assert_int_equal(count_events(oev, "session_ended", NULL), 1);
    assert_int_equal(count_events(oev, "signal", "HOIST"), 1);
    assert_int_equal(count_events(oev, "signal", "STOP"), 0);

    assert_int_equal(it_server_stop(&f.ps, &f.srv, 10), 0);
    it_fixture_stop(&f);
}

/* A scenario's own timeline of conditions: the quick lift, resolved (its crane definition
 * inline), with two conditions added, run by the server as commands from "scenario". */
static void a_scenarios_timeline_of_conditions_runs_as_commands_from_the_scenario(void **state)
{
    (void)state;
    char dir[256], path[512], err[512];
    assert_int_equal(it_tmpdir(dir, sizeof dir, "conditions"), 0);
    scenario *sc = calloc(1, sizeof *sc);
    assert_non_null(sc);
    char *json = NULL;
    const char *sets[] = {
        "/conditions=[\"0.5 gust 4 0.25 1\",\"1 fault TC1 lmi_drift 20 announced\"]"};
    int rc = scenario_load_file(sc, CRANE_SOURCE_DIR "/tests/integration/data/quick-lift.json",
                                sets, 1, &json, err, sizeof err);
    if (rc)
        print_error("%s\n", err);
    assert_int_equal(rc, 0);
    free(sc);
    snprintf(path, sizeof path, "%s/conditions.json", dir);
    assert_int_equal(it_write_file(path, json), 0);
    free(json);

    it_procs ps;
    memset(&ps, 0, sizeof ps);
    it_server srv;
    char serr[512];
    snprintf(serr, sizeof serr, "%s/server.err", dir);
    const char *args[] = {"--scenario", path, "--no-record", NULL};
    assert_int_equal(it_server_start(&ps, &srv, args, serr, 15.0), 0);
    const char *obs = it_server_code(&srv, "observer", NULL);
    assert_non_null(obs);
    const char *oargs[] = {"--duration", "3", NULL};
    pid_t p = it_client_start(&ps, srv.port, obs, "observer", dir, oargs);
    assert_int_equal(it_wait(&ps, p, 20), 0);
    char ev[512];
    it_client_file(ev, sizeof ev, dir, "observer", "jsonl");
    static it_event e[MAX_EV];
    int n = it_read_events(ev, e, MAX_EV);
    int gust = -1, drift = -1;
    for (int i = 0; i < n; i++) {
        if (strcmp(e[i].type, "gust") == 0 && strcmp(e[i].a, "scenario") == 0)
            gust = i;
        if (strcmp(e[i].type, "fault") == 0 && strcmp(e[i].b, "lmi_drift") == 0)
            drift = i;
    }
    assert_int_ge(gust, 0);
    assert_int_ge(drift, 0);
    /* At their simulated times: tick = t / dt with dt 1/120 s, from the step boundary
     * nearest (the tick the command went in at, which the event carries). */
    assert_in_range(e[gust].tick, 60 - 2, 60 + 2);
    assert_in_range(e[drift].tick, 120 - 2, 120 + 2);
    assert_int_equal(it_server_stop(&ps, &srv, 10), 0);
    it_procs_kill_all(&ps);
}

/* Whether the server's log has a "stats" line whose join_wrong= counter is n. */
static int stats_join_wrong(const char *log, int n, double timeout_s)
{
    char want[48];
    snprintf(want, sizeof want, " join_wrong=%d ", n);
    return it_file_wait_for(log, want, timeout_s);
}

/* What a seat's code cannot do: an operator's commands to open and to end a session are
 * refused as unauthorised (counted on the operator's line when it leaves), nothing opens
 * and nothing ends; the session's instructor is refused both by name. A wrong admin code
 * is charged to the join limiter as a wrong join code is: the server's join_wrong counter
 * (its --stats line) counts one of each. */
static void an_operator_cannot_open_or_end_sessions_and_a_wrong_admin_code_counts(void **state)
{
    (void)state;
    it_fixture f;
    const char *args[] = {"--scenarios", CRANE_SOURCE_DIR "/scenarios",
                          "--codes",     "admin=ADMIN42",
                          "--no-record", "--stats",
                          "0.2",         NULL};
    assert_int_equal(it_fixture_start(&f, "seatcodes", args), 0);
    char opath[512];
    pid_t p = scripted(&f.ps, f.srv.port, f.dir, "ADMIN42", "admin",
                       "0 open s0-tower-lift.json\n0.5 end\n");
    assert_int_equal(it_wait(&f.ps, p, 20), 0);
    it_client_file(opath, sizeof opath, f.dir, "admin", "out");
    char op[32], ins[32];
    assert_int_equal(seat_code(opath, "operator", op, sizeof op), 1);
    assert_int_equal(seat_code(opath, "instructor", ins, sizeof ins), 1);
    assert_int_equal(stats_join_wrong(f.srv.err_path, 0, 5), 1);

    /* The operator, in process, sends the admin's two commands. */
    cl_client *oper = it_join(f.srv.port, op, "trainee", 20);
    assert_non_null(oper);
    msg_instructor open = {.cmd = ICMD_OPEN_SESSION, .crane = -1};
    snprintf(open.scenario, sizeof open.scenario, "s0-tower-lift.json");
    msg_instructor end = {.cmd = ICMD_END_SESSION, .session_id = 1, .crane = -1};
    /* The client library does not send them from an operator's seat; a hostile client
     * sends the bytes anyway. */
    assert_int_equal(cl_client_send_instructor(oper, &open), CL_EROLE);
    uint8_t buf[512];
    int n = proto_encode_instructor(buf, sizeof buf, &open);
    assert_int_gt(n, 0);
    assert_int_equal(cl_client_send_raw(oper, PROTO_CH_CONTROL, buf, (size_t)n, 1), 0);
    n = proto_encode_instructor(buf, sizeof buf, &end);
    assert_int_gt(n, 0);
    assert_int_equal(cl_client_send_raw(oper, PROTO_CH_CONTROL, buf, (size_t)n, 1), 0);
    /* the session still runs and the operator is still in it */
    double until = it_now() + 1.5;
    while (it_now() < until)
        cl_client_service(oper, 20);
    assert_int_equal(cl_client_state(oper), CL_STATE_JOINED);
    cl_client_destroy(oper);
    assert_int_equal(it_file_wait_for(f.srv.err_path, "'trainee' (127.0.0.1:", 5), 1);
    char *log = it_read_file(f.srv.err_path, NULL);
    assert_non_null(log);
    const char *line = strstr(log, "'trainee' (127.0.0.1:");
    assert_non_null(line);
    unsigned long long msgs = 0, bad = 0, unauth = 0;
    const char *counts = strstr(line, " disconnected: ");
    assert_non_null(counts);
    assert_int_equal(sscanf(counts, " disconnected: %llu messages, %llu bad, %llu unauthorised",
                            &msgs, &bad, &unauth),
                     3);
    assert_int_equal(bad, 0);
    assert_int_equal(unauth, 2);
    free(log);

    /* The session's instructor tries both too (two scripts: an open waits for its
     * session's lines). */
    p = scripted(&f.ps, f.srv.port, f.dir, ins, "instructor",
                 "0 open s0-tower-lift.json\n0.5 end\n");
    assert_int_equal(it_wait(&f.ps, p, 20), 0);
    p = scripted(&f.ps, f.srv.port, f.dir, ins, "instructor2", "0 end_session 1\n0.5 end\n");
    assert_int_equal(it_wait(&f.ps, p, 20), 0);
    assert_int_equal(
        it_file_wait_for(f.srv.err_path, "'instructor': open session refused: not the admin", 2),
        1);
    assert_int_equal(
        it_file_wait_for(f.srv.err_path, "'instructor2': end session refused: not the admin", 2),
        1);

    /* One wrong seat-like code and one wrong admin-like code: both are wrong join codes. */
    p = scripted(&f.ps, f.srv.port, f.dir, "ZZZZ-ZZZZ", "guess1", "0 end\n");
    assert_int_equal(it_wait(&f.ps, p, 20), 3 /* APP_EXIT_REJECTED */);
    assert_int_equal(stats_join_wrong(f.srv.err_path, 1, 5), 1);
    p = scripted(&f.ps, f.srv.port, f.dir, "ADMIN43", "guess2", "0 end\n");
    assert_int_equal(it_wait(&f.ps, p, 20), 3 /* APP_EXIT_REJECTED */);
    char path[512];
    it_client_file(path, sizeof path, f.dir, "guess2", "err");
    assert_int_equal(it_file_wait_for(path, "rejected (bad_code)", 1), 1);
    assert_int_equal(stats_join_wrong(f.srv.err_path, 2, 5), 1);

    /* nothing was opened and nothing ended */
    log = it_read_file(f.srv.err_path, NULL);
    assert_non_null(log);
    assert_not_contains(log, "session 2");
    assert_not_contains(log, "session_ended");
    free(log);

    assert_int_equal(it_server_stop(&f.ps, &f.srv, 10), 0);
    it_fixture_stop(&f);
}

/* The recording the server's log names ("session 1: recording to PATH (catalog id N)"). */
static void the_recording(const char *log_path, char *out, size_t cap)
{
    char *log = it_read_file(log_path, NULL);
    assert_non_null(log);
    const char *at = strstr(log, "session 1: recording to ");
    assert_non_null(at);
    at += strlen("session 1: recording to ");
    size_t n = strcspn(at, " \n");
    snprintf(out, cap, "%.*s", (int)n, at);
    free(log);
    assert_contains(out, ".crec");
}

/* The ticks of the events of this type in a JSON-lines file, in order; their count. */
static int event_ticks(const char *path, const char *type, uint32_t *ticks, int max)
{
    static it_event ev[MAX_EV];
    int n = it_read_events(path, ev, MAX_EV), k = 0;
    for (int i = 0; i < n && k < max; i++)
        if (strcmp(ev[i].type, type) == 0)
            ticks[k++] = ev[i].tick;
    return k;
}

/* An instructor's pause, resume and reset in a recorded live session (the quick lift, three
 * times faster than real time): crane-sim --replay re-simulates the recording through the
 * reset to every stored state hash (exit 0, no DIVERGED), and writes the paused, resumed and
 * reset events at the ticks the live session sent them; the pause and the resume are at one
 * tick, as crane-sim's own pause lines are (test_crane_sim_cli): the world and its tick
 * stand still while paused. */
static void a_live_session_with_pause_and_reset_replays_in_crane_sim_to_its_hashes(void **state)
{
    (void)state;
    char tmp[256], data[300];
    assert_int_equal(it_tmpdir(tmp, sizeof tmp, "pausereset-data"), 0);
    snprintf(data, sizeof data, "%s/data", tmp);
    it_fixture f;
    const char *args[] = {"--scenario",
                          CRANE_SOURCE_DIR "/tests/integration/data/quick-lift.json",
                          "--time-scale",
                          "3",
                          "--data-dir",
                          data,
                          NULL};
    assert_int_equal(it_fixture_start(&f, "pausereset", args), 0);
    const char *op = it_server_code(&f.srv, "operator", "TC1");
    const char *ins = it_server_code(&f.srv, "instructor", NULL);
    assert_non_null(op);
    assert_non_null(ins);
    const char *const oargs[] = {"--time-scale",
                                 "3",
                                 "--duration",
                                 "12",
                                 "--script",
                                 CRANE_SOURCE_DIR "/tests/integration/data/quick-lift.script",
                                 NULL};
    pid_t oper = it_client_start(&f.ps, f.srv.port, op, "operator", f.dir, oargs);
    assert_int_gt(oper, 0);
    char sp[512];
    snprintf(sp, sizeof sp, "%s/instructor.script", f.dir);
    assert_int_equal(it_write_file(sp, "# a pause mid-slew, a reset, the conditions kept over it\n"
                                       "1 fault TC1 lmi_drift 20\n"
                                       "3 pause\n"
                                       "4 resume\n"
                                       "6 reset\n"
                                       "6.5 gust 3 0.5 2\n"
                                       "8 end\n"),
                     0);
    const char *const iargs[] = {"--time-scale", "3", "--script", sp, NULL};
    pid_t ip = it_client_start(&f.ps, f.srv.port, ins, "instructor", f.dir, iargs);
    assert_int_gt(ip, 0);
    assert_int_equal(it_wait(&f.ps, ip, 60), 0);
    assert_int_equal(it_wait(&f.ps, oper, 60), 0);
    assert_int_equal(it_server_stop(&f.ps, &f.srv, 10), 0);

    char file[600], ev[400], out[400], err[400], bin[512];
    the_recording(f.srv.err_path, file, sizeof file);
    it_bin(bin, sizeof bin, "crane-sim");
    snprintf(ev, sizeof ev, "%s/replay.jsonl", f.dir);
    snprintf(out, sizeof out, "%s/replay.out", f.dir);
    snprintf(err, sizeof err, "%s/replay.err", f.dir);
    const char *rargs[] = {bin, "--replay", file, "--events", ev, "--hash", NULL};
    int rc = it_run(&f.ps, rargs, out, err, 120);
    if (rc != 0) {
        char *msg = it_read_file(err, NULL);
        fail_msg("crane-sim --replay exited %d: %s", rc, msg ? msg : "");
    }
    char *text = it_read_file(err, NULL);
    assert_non_null(text);
    assert_not_contains(text, "DIVERGED");
    free(text);

    /* the live session's events, as the instructor got them, and the replay's */
    char iev[512];
    it_client_file(iev, sizeof iev, f.dir, "instructor", "jsonl");
    uint32_t lp[4], lr[4], lx[4], rp[4], rr[4], rx[4];
    assert_int_equal(event_ticks(iev, "paused", lp, 4), 1);
    assert_int_equal(event_ticks(iev, "resumed", lr, 4), 1);
    assert_int_equal(event_ticks(iev, "reset", lx, 4), 1);
    assert_int_equal(event_ticks(ev, "paused", rp, 4), 1);
    assert_int_equal(event_ticks(ev, "resumed", rr, 4), 1);
    assert_int_equal(event_ticks(ev, "reset", rx, 4), 1);
    printf("live: paused at %u, resumed at %u, reset at %u\n", lp[0], lr[0], lx[0]);
    assert_int_equal(lp[0], lr[0]);
    assert_int_equal(rp[0], lp[0]);
    assert_int_equal(rr[0], lr[0]);
    assert_int_equal(rx[0], lx[0]);
    assert_int_gt(lx[0], lr[0]);
    it_fixture_stop(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(a_course_is_opened_conditioned_faulted_and_ended_by_its_trainer),
        cmocka_unit_test(a_scenarios_timeline_of_conditions_runs_as_commands_from_the_scenario),
        cmocka_unit_test(an_operator_cannot_open_or_end_sessions_and_a_wrong_admin_code_counts),
        cmocka_unit_test(a_live_session_with_pause_and_reset_replays_in_crane_sim_to_its_hashes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
