/*
 * test_session_record.c: every live session is recorded, and the recording is the session.
 * The real crane-server records a scripted lift (an operator, two signal persons and an
 * instructor who pauses, sets the wind and injects and clears a fault); crane-sim --replay
 * re-simulates the file with every stored hash matching, twice to the same CSV, and its
 * state at every tick the instructor saw equals that snapshot to the wire's millimetre. A
 * kill -9 loses at most the last second, and the catalog lists the crashed session as
 * incomplete. A data directory that cannot be used leaves the session running and says so.
 */
#include "client.h"
#include "harness.h"

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SCENARIO CRANE_SOURCE_DIR "/tests/integration/data/quick-lift.json"
#define SCRIPT CRANE_SOURCE_DIR "/tests/integration/data/quick-lift.script"
#define SIGNALS CRANE_SOURCE_DIR "/tests/integration/data/signals.script"
#define MAX_SEEN 8192
#define MAX_EV 512

typedef struct {
    it_fixture it; /* the folder and the servers the cases start */
    char data[300];
    char err[300];
} fixture;

static int setup(void **state)
{
    fixture *f = it_fixture_open(sizeof *f, "record");
    if (!f)
        return -1;
    snprintf(f->data, sizeof f->data, "%s/data", f->it.dir);
    snprintf(f->err, sizeof f->err, "%s/server.err", f->it.dir);
    *state = f;
    return 0;
}

static void start_server(fixture *f, const char *data_dir)
{
    const char *args[] = {"--scenario", SCENARIO, "--data-dir", data_dir, NULL};
    if (it_server_start(&f->it.ps, &f->it.srv, args, f->err, 15.0) != 0)
        fail_msg("crane-server did not start; see %s", f->err);
}

static cl_client *join(const fixture *f, const char *role, const char *name)
{
    const char *code = it_server_code(&f->it.srv, role, strcmp(role, "operator") ? NULL : "TC1");
    assert_non_null(code);
    cl_client *cl = it_join(f->it.srv.port, code, name, 30);
    assert_non_null(cl);
    return cl;
}

/* Runs `prog args...` to completion (at most timeout_s) with stdout to out_path; returns
 * its exit status. */
static int run(fixture *f, const char *const *argv, const char *out_path, double timeout_s)
{
    char err[400];
    snprintf(err, sizeof err, "%s/run.err", f->it.dir);
    return it_run(&f->it.ps, argv, out_path, err, timeout_s);
}

/* The catalog as crane-server --list-recordings --json prints it. */
static cJSON *list_recordings(fixture *f, const char *data_dir)
{
    char bin[512], out[400];
    it_bin(bin, sizeof bin, "crane-server");
    snprintf(out, sizeof out, "%s/list.json", f->it.dir);
    const char *argv[] = {bin, "--list-recordings", "--data-dir", data_dir, "--json", NULL};
    assert_int_equal(run(f, argv, out, 30), 0);
    char *text = it_read_file(out, NULL);
    assert_non_null(text);
    cJSON *j = cJSON_Parse(text);
    if (!j)
        fail_msg("--list-recordings --json printed no JSON:\n%s", text);
    free(text);
    if (!cJSON_IsArray(j))
        fail_msg("--list-recordings --json printed no array (type %d)", j->type);
    return j;
}

static const char *str_of(const cJSON *o, const char *key)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    if (!cJSON_IsString(v))
        fail_msg("the catalog row's \"%s\" is not a string", key);
    return v->valuestring;
}

static double num_of(const cJSON *o, const char *key)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    if (!cJSON_IsNumber(v))
        fail_msg("the catalog row's \"%s\" is not a number", key);
    return v->valuedouble;
}

typedef struct {
    uint32_t tick;
    int32_t x[3]; /* the load's position on the wire (mm) */
} seen_state;

/* The quick lift's load, "bundle", is body 1 (after the hook block). */
#define LOAD 1

static void service_all(cl_client **cl, int n, double s, seen_state *seen, int *n_seen)
{
    double end = it_now() + s;
    while (it_now() < end) {
        for (int i = 0; i < n; i++)
            cl_client_service(cl[i], 2);
        const proto_state *st = cl_client_latest(cl[0]);
        if (seen && st && st->n_bodies > LOAD && *n_seen < MAX_SEEN &&
            (*n_seen == 0 || seen[*n_seen - 1].tick != st->tick)) {
            seen[*n_seen].tick = st->tick;
            memcpy(seen[*n_seen].x, st->body[LOAD].x, sizeof seen[*n_seen].x);
            (*n_seen)++;
        }
    }
}

static void instructor_cmd(cl_client *cl, msg_instructor m)
{
    m.session_id = cl_client_welcome(cl)->session_id;
    if (m.crane == 0 && m.cmd != ICMD_FAULT)
        m.crane = -1;
    assert_int_equal(cl_client_send_instructor(cl, &m), 0);
}

static void a_recorded_session_replays_bit_identically_and_as_the_crew_saw_it(void **state)
{
    fixture *f = *state;
    start_server(f, f->data);
    cl_client *ins = join(f, "instructor", "instructor");
    cl_client *all[1] = {ins};
    const char *sig = it_server_code(&f->it.srv, "signal", NULL);
    const char *op = it_server_code(&f->it.srv, "operator", "TC1");
    const char *const signal_args[] = {"--duration", "40", "--script", SIGNALS, NULL};
    const char *const script_args[] = {"--duration", "40", "--script", SCRIPT, NULL};
    assert_gt(it_client_start(&f->it.ps, f->it.srv.port, sig, "ground", f->it.dir, signal_args), 0);
    assert_gt(it_client_start(&f->it.ps, f->it.srv.port, sig, "roof", f->it.dir, signal_args), 0);
    static seen_state seen[MAX_SEEN];
    int n_seen = 0;
    service_all(all, 1, 1.0, seen, &n_seen);
    pid_t opid = it_client_start(&f->it.ps, f->it.srv.port, op, "operator", f->it.dir, script_args);
    assert_int_gt(opid, 0);
    service_all(all, 1, 2.0, seen, &n_seen);
    instructor_cmd(ins, (msg_instructor){.cmd = ICMD_SET_WIND, .wind = {3.0f, 0.5f, 1.0f, 8.0f}});
    service_all(all, 1, 1.0, seen, &n_seen);
    instructor_cmd(ins, (msg_instructor){.cmd = ICMD_FAULT, .fault = FAULT_LMI_FAIL, .crane = 0});
    service_all(all, 1, 1.0, seen, &n_seen);
    instructor_cmd(ins, (msg_instructor){.cmd = ICMD_PAUSE, .crane = -1});
    service_all(all, 1, 0.5, seen, &n_seen);
    instructor_cmd(ins, (msg_instructor){.cmd = ICMD_RESUME, .crane = -1});
    service_all(all, 1, 1.0, seen, &n_seen);
    instructor_cmd(ins, (msg_instructor){.cmd = ICMD_FAULT, .fault = FAULT_CLEAR, .crane = -1});
    /* The operator's script completes the lift; the instructor watches until then. */
    double deadline = it_now() + 60;
    int complete = 0;
    while (!complete && it_now() < deadline) {
        service_all(all, 1, 0.2, seen, &n_seen);
        msg_event e;
        while (cl_client_next_event(ins, &e))
            complete |= e.type == PEV_SIM_BASE + EV_COMPLETE;
    }
    assert_int_equal(complete, 1);
    service_all(all, 1, 1.0, seen, &n_seen);
    assert_int_equal(it_wait(&f->it.ps, opid, 60), 0);
    assert_int_equal(scenario_find_body(cl_client_scenario(ins), "bundle"), LOAD);
    cl_client_destroy(ins);
    assert_int_equal(it_server_stop(&f->it.ps, &f->it.srv, 15), 0);
    assert_int_gt(n_seen, 100);

    /* The catalog: one row, finished, completed, with the seats who held them. */
    cJSON *rows = list_recordings(f, f->data);
    assert_int_equal(cJSON_GetArraySize(rows), 1);
    const cJSON *row = cJSON_GetArrayItem(rows, 0);
    assert_string_equal(str_of(row, "result"), "completed");
    assert_contains(str_of(row, "seats"), "operator");
    assert_contains(str_of(row, "seats"), "ground");
    assert_in_range((long)num_of(row, "duration_s"), 10, 120);
    char file[512];
    snprintf(file, sizeof file, "%s", str_of(row, "file"));
    cJSON_Delete(rows);

    /* Replayed twice offline: no divergence (exit 0), the same CSV and hash. */
    char sim[512], a_csv[400], b_csv[400], a_ev[400], a_out[400], b_out[400];
    it_bin(sim, sizeof sim, "crane-sim");
    snprintf(a_csv, sizeof a_csv, "%s/a.csv", f->it.dir);
    snprintf(b_csv, sizeof b_csv, "%s/b.csv", f->it.dir);
    snprintf(a_ev, sizeof a_ev, "%s/a.jsonl", f->it.dir);
    snprintf(a_out, sizeof a_out, "%s/a.out", f->it.dir);
    snprintf(b_out, sizeof b_out, "%s/b.out", f->it.dir);
    const char *ra[] = {sim, "--replay", file, "--csv",  a_csv, "--rate",
                        "0", "--events", a_ev, "--hash", NULL};
    const char *rb[] = {sim, "--replay", file, "--csv", b_csv, "--rate", "0", "--hash", NULL};
    assert_int_equal(run(f, ra, a_out, 120), 0);
    assert_int_equal(run(f, rb, b_out, 120), 0);
    size_t la = 0, lb = 0;
    char *ta = it_read_file(a_csv, &la), *tb = it_read_file(b_csv, &lb);
    assert_non_null(ta);
    assert_non_null(tb);
    assert_int_equal(la, lb);
    assert_memory_equal(ta, tb, la);
    free(ta);
    free(tb);
    char *ha = it_read_file(a_out, NULL), *hb = it_read_file(b_out, NULL);
    assert_non_null(ha);
    assert_non_null(hb);
    assert_int_equal(strlen(ha), 17); /* 16 hex digits and a newline */
    assert_string_equal(ha, hb);
    free(ha);
    free(hb);

    /* The recorded events are the session's: the instructor's actions, the signals, the
     * completion. */
    static it_event ev[MAX_EV];
    int n = it_read_events(a_ev, ev, MAX_EV);
    int wind = 0, fault = 0, paused = 0, signal = 0, joined = 0;
    complete = 0;
    for (int i = 0; i < n; i++) {
        wind += strcmp(ev[i].type, "wind_set") == 0;
        fault += strcmp(ev[i].type, "fault") == 0;
        paused += strcmp(ev[i].type, "paused") == 0;
        signal += strcmp(ev[i].type, "signal") == 0;
        complete += strcmp(ev[i].type, "complete") == 0;
        joined += strcmp(ev[i].type, "role_joined") == 0;
    }
    assert_int_equal(wind, 1);
    assert_int_equal(fault, 2);
    assert_int_equal(paused, 1);
    assert_int_equal(complete, 1);
    assert_in_range(signal, 4, 100);
    assert_in_range(joined, 4, 10);

    /* What the instructor was sent at each tick is what the replay computes at that tick,
     * to the wire's millimetre. */
    it_csv c;
    assert_int_equal(it_csv_read(a_csv, &c), 0);
    int kt = it_csv_col(&c, "t");
    int kx = it_csv_col(&c, "bundle.x"), ky = it_csv_col(&c, "bundle.y");
    int kz = it_csv_col(&c, "bundle.z");
    assert_int_ge(kt, 0);
    assert_int_gt(kx, 0);
    assert_int_gt(ky, 0);
    assert_int_gt(kz, 0);
    double dt = 1.0 / 120;
    int compared = 0;
    for (int i = 0; i < n_seen; i++) {
        double t = seen[i].tick * dt;
        /* --rate 0: one row per step; row k is tick k */
        int r = (int)seen[i].tick;
        if (r >= c.n_rows || fabs(it_csv_at(&c, r, kt) - t) > 1e-6)
            continue;
        double err = fmax(fabs(it_csv_at(&c, r, kx) - seen[i].x[0] / 1000.0),
                          fmax(fabs(it_csv_at(&c, r, ky) - seen[i].x[1] / 1000.0),
                               fabs(it_csv_at(&c, r, kz) - seen[i].x[2] / 1000.0)));
        if (err > 0.00051)
            fail_msg("tick %u: the replay's load is %.4f mm from the snapshot's", seen[i].tick,
                     err * 1000);
        compared++;
    }
    it_csv_free(&c);
    assert_in_range(compared, n_seen / 2, n_seen);
}

static void a_kill_9_loses_at_most_the_last_second_and_the_catalog_lists_it(void **state)
{
    fixture *f = *state;
    start_server(f, f->data);
    cl_client *obs = join(f, "observer", "watcher");
    cl_client *all[1] = {obs};
    const char *op = it_server_code(&f->it.srv, "operator", "TC1");
    const char *const script_args[] = {"--duration", "40", "--script", SCRIPT, NULL};
    assert_gt(it_client_start(&f->it.ps, f->it.srv.port, op, "operator", f->it.dir, script_args),
              0);
    /* Some 6 s of the lift (720 steps), however long the machine takes to run them. */
    double until = it_now() + 60;
    const proto_state *st = NULL;
    while (it_now() < until && !((st = cl_client_latest(obs)) && st->tick >= 720))
        service_all(all, 1, 0.05, NULL, NULL);
    assert_non_null(st);
    uint32_t seen_tick = st->tick;
    it_kill(f->it.srv.pid);
    assert_int_equal(it_wait(&f->it.ps, f->it.srv.pid, 10), 128 + 9);
    cl_client_destroy(obs);
    assert_in_range(seen_tick, 720, 100000);

    cJSON *rows = list_recordings(f, f->data);
    assert_int_equal(cJSON_GetArraySize(rows), 1);
    const cJSON *row = cJSON_GetArrayItem(rows, 0);
    assert_string_equal(str_of(row, "result"), "incomplete");
    double dt = 1.0 / 120;
    /* At most one second of steps (120) was not flushed when the server died. */
    assert_in_range((long)lround(num_of(row, "duration_s") / dt), (long)seen_tick - 120, 100000);
    char file[512];
    snprintf(file, sizeof file, "%s", str_of(row, "file"));
    cJSON_Delete(rows);

    char sim[512], csv[400], out[400];
    it_bin(sim, sizeof sim, "crane-sim");
    snprintf(csv, sizeof csv, "%s/crash.csv", f->it.dir);
    snprintf(out, sizeof out, "%s/crash.out", f->it.dir);
    const char *argv[] = {sim, "--replay", file, "--csv", csv, "--rate", "0", NULL};
    assert_int_equal(run(f, argv, out, 60), 0);
    it_csv c;
    assert_int_equal(it_csv_read(csv, &c), 0);
    double last_t = it_csv_at(&c, c.n_rows - 1, it_csv_col(&c, "t"));
    it_csv_free(&c);
    assert_in_range((long)lround(last_t / dt), (long)seen_tick - 120, 100000);
}

static void
a_data_directory_that_cannot_be_used_leaves_the_session_running_and_says_so(void **state)
{
    fixture *f = *state;
    start_server(f, "/dev/null/crane-data");
    cl_client *obs = join(f, "observer", "watcher");
    int told = 0;
    double deadline = it_now() + 30;
    msg_event e;
    while (!told && it_now() < deadline) {
        cl_client_service(obs, 10);
        while (cl_client_next_event(obs, &e))
            if (e.type == PEV_RECORDING_STOPPED) {
                told = 1;
                assert_contains(e.b, "/dev/null/crane-data");
            }
    }
    assert_int_equal(told, 1);
    /* The session goes on. (The event can come before the first snapshot: it follows the
     * welcome on the control channel, the snapshot comes with the next tick.) */
    while (!cl_client_latest(obs) && it_now() < deadline)
        cl_client_service(obs, 10);
    assert_non_null(cl_client_latest(obs));
    uint32_t t0 = cl_client_latest(obs)->tick;
    cl_client *all[1] = {obs};
    service_all(all, 1, 1.0, NULL, NULL);
    assert_int_equal(cl_client_state(obs), CL_STATE_JOINED);
    assert_in_range(cl_client_latest(obs)->tick, t0 + 1, t0 + 100000);
    cl_client_destroy(obs);
    it_assert_file_wait_for(f->err, "recording is off", 30);
    assert_int_equal(it_server_stop(&f->it.ps, &f->it.srv, 15), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(
            a_recorded_session_replays_bit_identically_and_as_the_crew_saw_it, setup,
            it_fixture_teardown),
        cmocka_unit_test_setup_teardown(
            a_kill_9_loses_at_most_the_last_second_and_the_catalog_lists_it, setup,
            it_fixture_teardown),
        cmocka_unit_test_setup_teardown(
            a_data_directory_that_cannot_be_used_leaves_the_session_running_and_says_so, setup,
            it_fixture_teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
