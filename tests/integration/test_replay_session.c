/*
 * test_replay_session.c: a recording hosted by the real crane-server as a replay session.
 * Clients join it with its codes; they get its status and timeline; the instructor plays it
 * at 16x to the end and every member gets the recorded events in order; a seek shows the
 * recorded state of that step (checked against crane-sim --replay's CSV of the same file);
 * jumping to the next mark lands on it; a branch from a paused moment is a new live
 * session that starts from that state. A server that records opens its own catalog's
 * recordings for an instructor by id.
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

#define SCENARIO CRANE_SOURCE_DIR "/tests/integration/data/quick-lift.json"
#define SCRIPT CRANE_SOURCE_DIR "/tests/integration/data/quick-lift.script"
#define LOAD 1 /* the quick lift's bundle: body 1, after the hook block */
#define MAX_EV 256

typedef struct {
    it_fixture it; /* the folder and the servers the cases start */
    char rec[300];
    char csv[300];
    char events[300];
} fixture;

/* A recording of the scripted quick lift made by crane-sim, and its offline replay. */
static int setup(void **state)
{
    fixture *f = it_fixture_open(sizeof *f, "replay");
    if (!f)
        return -1;
    snprintf(f->rec, sizeof f->rec, "%s/lift.crec", f->it.dir);
    snprintf(f->csv, sizeof f->csv, "%s/lift.csv", f->it.dir);
    snprintf(f->events, sizeof f->events, "%s/lift.jsonl", f->it.dir);
    char sim[512];
    it_bin(sim, sizeof sim, "crane-sim");
    const char *rec[] = {sim,  SCENARIO,   "--script", SCRIPT, "--duration",
                         "20", "--record", f->rec,     NULL};
    const char *rep[] = {sim,      "--replay", f->rec,     "--csv",   f->csv,
                         "--rate", "0",        "--events", f->events, NULL};
    char err[400];
    snprintf(err, sizeof err, "%s/run.err", f->it.dir);
    if (it_run(&f->it.ps, rec, NULL, err, 60) != 0 || it_run(&f->it.ps, rep, NULL, err, 60) != 0) {
        it_fixture_destroy(f);
        return -1;
    }
    *state = f;
    return 0;
}

static cl_client *join_code(const fixture *f, const char *code, const char *name)
{
    cl_client *cl = it_join(f->it.srv.port, code, name, 30);
    assert_non_null(cl);
    return cl;
}

static cl_client *join(const fixture *f, uint32_t session, const char *role, const char *name)
{
    for (int i = 0; i < f->it.srv.n_seats; i++)
        if (f->it.srv.seats[i].session == session && strcmp(f->it.srv.seats[i].role, role) == 0)
            return join_code(f, f->it.srv.seats[i].code, name);
    fail_msg("no %s seat in session %u", role, session);
    return NULL;
}

typedef struct {
    msg_event ev[MAX_EV];
    int n;
} event_log;

static void pump(cl_client **cl, event_log **logs, int n, double s)
{
    double end = it_now() + s;
    do {
        for (int i = 0; i < n; i++) {
            cl_client_service(cl[i], 2);
            msg_event e;
            while (cl_client_next_event(cl[i], &e))
                if (logs && logs[i] && logs[i]->n < MAX_EV)
                    logs[i]->ev[logs[i]->n++] = e;
        }
    } while (it_now() < end);
}

/* Services until the instructor's newest replay status satisfies pred (at most 20 s). */
static const msg_replay_status *wait_status(cl_client **cl, event_log **logs, int n,
                                            int (*pred)(const msg_replay_status *, uint64_t),
                                            uint64_t arg)
{
    double deadline = it_now() + 20;
    while (it_now() < deadline) {
        pump(cl, logs, n, 0.02);
        const msg_replay_status *st = cl_client_replay_status(cl[0], NULL);
        if (st && pred(st, arg))
            return st;
    }
    fail_msg("the replay status never became what the test waits for");
    return NULL;
}

static int at_step(const msg_replay_status *st, uint64_t step)
{
    return st->step == step && !st->playing;
}
static int ended(const msg_replay_status *st, uint64_t unused)
{
    (void)unused;
    return st->step == st->last_step && !st->playing;
}

static void command(cl_client *cl, msg_instructor m)
{
    m.session_id = cl_client_welcome(cl)->session_id;
    m.crane = -1;
    assert_int_equal(cl_client_send_instructor(cl, &m), 0);
}

/* The state an observer holds now, against the offline replay's row for that step. */
static void assert_state_is_the_recorded_one(cl_client *obs, const it_csv *c, uint64_t step,
                                             double wait_s)
{
    double deadline = it_now() + wait_s;
    const proto_state *st = NULL;
    int kx = it_csv_col(c, "bundle.x"), ky = it_csv_col(c, "bundle.y"),
        kz = it_csv_col(c, "bundle.z");
    assert_int_gt(kx, 0);
    assert_int_gt(ky, 0);
    assert_int_gt(kz, 0);
    assert_in_range(step, 0, (uint64_t)c->n_rows - 1);
    double want[3] = {it_csv_at(c, (int)step, kx), it_csv_at(c, (int)step, ky),
                      it_csv_at(c, (int)step, kz)};
    double err = 1e9;
    while (it_now() < deadline) {
        cl_client_service(obs, 5);
        st = cl_client_latest(obs);
        if (!st)
            continue;
        err = 0;
        for (int k = 0; k < 3; k++)
            err = fmax(err, fabs(st->body[LOAD].x[k] / 1000.0 - want[k]));
        if (err <= 0.00051)
            return;
    }
    fail_msg("at step %llu the observer's load is %.1f mm from the recorded state",
             (unsigned long long)step, err * 1000);
}

static void a_replay_session_plays_seeks_jumps_and_branches(void **state)
{
    fixture *f = *state;
    char err_path[400];
    snprintf(err_path, sizeof err_path, "%s/server.err", f->it.dir);
    const char *args[] = {"--replay", f->rec, "--no-record", NULL};
    if (it_server_start(&f->it.ps, &f->it.srv, args, err_path, 15.0) != 0)
        fail_msg("crane-server did not start; see %s", err_path);
    cl_client *ins = join(f, 1, "instructor", "instructor");
    cl_client *obs = join(f, 1, "observer", "observer");
    cl_client *both[2] = {ins, obs};
    static event_log lins, lobs;
    event_log *logs[2] = {&lins, &lobs};
    it_csv c;
    assert_int_equal(it_csv_read(f->csv, &c), 0);

    /* Joined paused at the first step, with the timeline's marks (the waits below guard
     * against a hang only; nothing here is timed). */
    const msg_replay_status *st = wait_status(both, logs, 2, at_step, 0);
    assert_int_equal(st->last_step, (uint64_t)c.n_rows - 1);
    assert_int_equal(st->first_step, 0);
    assert_in_range(cl_client_replay_marks(obs)->n, 4, PROTO_MAX_MARKS);
    assert_non_null(cl_client_replay_status(obs, NULL));

    /* Played at 16x to the end: every member gets the recorded events, in order. */
    command(ins, (msg_instructor){.cmd = ICMD_SPEED, .speed = 16.0f});
    command(ins, (msg_instructor){.cmd = ICMD_RESUME});
    st = wait_status(both, logs, 2, ended, 0);
    assert_int_equal(st->divergences, 0);
    pump(both, logs, 2, 0.5);
    static it_event rec[MAX_EV];
    int n_rec = it_read_events(f->events, rec, MAX_EV);
    assert_in_range(n_rec, 4, MAX_EV);
    /* The observer's log: what it was sent once it had joined, then replay_end. */
    int k = 0, matched = 0;
    for (int i = 0; i < lobs.n; i++) {
        const char *name = proto_event_name(lobs.ev[i].type);
        if (lobs.ev[i].type >= PEV_ROLE_JOINED && lobs.ev[i].type <= PEV_RESUMED)
            continue; /* the replay session's own joins and play/pause */
        if (lobs.ev[i].type == PEV_REPLAY_END)
            break;
        while (k < n_rec && rec[k].tick == 0)
            k++; /* events of the first step happened before the replay started */
        assert_in_range(k, 0, n_rec - 1);
        assert_string_equal(name, rec[k].type);
        assert_string_equal(lobs.ev[i].b, rec[k].b);
        k++;
        matched++;
    }
    assert_in_range(matched, 4, n_rec);
    assert_int_equal(k, n_rec);

    /* A seek shows the recorded state of that step. */
    uint64_t target = (uint64_t)(c.n_rows / 3);
    command(ins, (msg_instructor){.cmd = ICMD_SEEK, .arg = target});
    st = wait_status(both, logs, 2, at_step, target);
    assert_state_is_the_recorded_one(obs, &c, target, 10);
    target = (uint64_t)(c.n_rows - 40);
    command(ins, (msg_instructor){.cmd = ICMD_SEEK, .arg = target});
    wait_status(both, logs, 2, at_step, target);
    assert_state_is_the_recorded_one(obs, &c, target, 10);
    command(ins, (msg_instructor){.cmd = ICMD_STEP});
    wait_status(both, logs, 2, at_step, target + 1);
    assert_state_is_the_recorded_one(obs, &c, target + 1, 10);

    /* From the start, the next mark is the first one. */
    command(ins, (msg_instructor){.cmd = ICMD_SEEK, .arg = 0});
    wait_status(both, logs, 2, at_step, 0);
    const msg_replay_marks *mk = cl_client_replay_marks(ins);
    uint64_t first_mark = 0;
    for (int i = 0; i < mk->n && first_mark == 0; i++)
        first_mark = mk->m[i].step;
    command(ins, (msg_instructor){.cmd = ICMD_NEXT_EVENT, .event_type = PROTO_ANY_EVENT});
    wait_status(both, logs, 2, at_step, first_mark);

    /* A branch from this paused moment: a live session starting from its state. */
    lins.n = 0;
    command(ins, (msg_instructor){.cmd = ICMD_BRANCH});
    double deadline = it_now() + 30;
    const msg_event *branch = NULL;
    while (!branch && it_now() < deadline) {
        pump(both, logs, 2, 0.05);
        for (int i = 0; i < lins.n; i++)
            if (lins.ev[i].type == PEV_BRANCH_OPENED)
                branch = &lins.ev[i];
    }
    assert_non_null(branch);
    assert_string_equal(branch->a, "session 2");
    cl_client *op = join_code(f, branch->b, "branch operator");
    assert_int_equal(cl_client_welcome(op)->session_id, 2);
    assert_int_equal(cl_client_welcome(op)->role, ROLE_OPERATOR);
    /* It starts paused where the replay stood, tick and state: the tick goes on from the
     * recorded step, and the load is where the recording has it then. */
    assert_int_equal(cl_client_welcome(op)->tick, first_mark);
    cl_client *ops[1] = {op};
    double until = it_now() + 20;
    while (!cl_client_latest(op) && it_now() < until)
        pump(ops, NULL, 1, 0.05);
    assert_non_null(cl_client_latest(op));
    assert_int_equal(cl_client_latest(op)->tick, first_mark);
    assert_int_equal(cl_client_latest(op)->paused, 1);
    assert_state_is_the_recorded_one(op, &c, first_mark, 10);
    it_csv_free(&c);
    cl_client_destroy(op);
    cl_client_destroy(obs);
    cl_client_destroy(ins);
    assert_int_equal(it_server_stop(&f->it.ps, &f->it.srv, 15), 0);
}

static void an_instructor_opens_a_recording_of_the_catalog_by_its_id(void **state)
{
    fixture *f = *state;
    char err_path[400], data[400];
    snprintf(err_path, sizeof err_path, "%s/server2.err", f->it.dir);
    snprintf(data, sizeof data, "%s/data", f->it.dir);
    const char *args[] = {"--scenario", SCENARIO, "--data-dir", data, NULL};
    if (it_server_start(&f->it.ps, &f->it.srv, args, err_path, 15.0) != 0)
        fail_msg("crane-server did not start; see %s", err_path);
    cl_client *ins = join(f, 1, "instructor", "instructor");
    cl_client *one[1] = {ins};
    pump(one, NULL, 1, 1.0);
    /* The session ends: its recording is finished and listed. */
    command(ins, (msg_instructor){.cmd = ICMD_END});
    double deadline = it_now() + 30;
    while (cl_client_state(ins) == CL_STATE_JOINED && it_now() < deadline)
        pump(one, NULL, 1, 0.05);
    cl_client_destroy(ins);
    /* A server started later on the same data directory has it in its catalog. */
    assert_int_equal(it_server_stop(&f->it.ps, &f->it.srv, 15), 0);
    if (it_server_start(&f->it.ps, &f->it.srv, args, err_path, 15.0) != 0)
        fail_msg("crane-server did not restart; see %s", err_path);
    ins = join(f, 1, "instructor", "instructor");
    one[0] = ins;
    command(ins, (msg_instructor){.cmd = ICMD_LIST_RECORDINGS});
    uint32_t gen = 0;
    deadline = it_now() + 10;
    while (gen == 0 && it_now() < deadline) {
        pump(one, NULL, 1, 0.05);
        cl_client_recordings(ins, &gen);
    }
    const msg_recording_list *l = cl_client_recordings(ins, NULL);
    /* The newest first: this server's own running session, then the ended one. */
    assert_int_equal(l->n, 2);
    assert_int_equal(l->r[1].id, 1);
    assert_int_equal(l->r[1].result, 2); /* ended without completing the lift */
    assert_int_equal(l->r[0].result, 0); /* running */
    command(ins, (msg_instructor){.cmd = ICMD_OPEN_RECORDING, .arg = 1});
    deadline = it_now() + 10;
    while (it_now() < deadline) {
        pump(one, NULL, 1, 0.05);
        const msg_replay_status *st = cl_client_replay_status(ins, NULL);
        if (st && cl_client_welcome(ins)->session_id == 2)
            break;
    }
    assert_int_equal(cl_client_welcome(ins)->session_id, 2);
    assert_non_null(cl_client_replay_status(ins, NULL));
    assert_int_equal(cl_client_replay_status(ins, NULL)->recording_id, 1);
    assert_in_range(cl_client_replay_status(ins, NULL)->last_step, 60, 100000);
    cl_client_destroy(ins);
    assert_int_equal(it_server_stop(&f->it.ps, &f->it.srv, 15), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(a_replay_session_plays_seeks_jumps_and_branches, setup,
                                        it_fixture_teardown),
        cmocka_unit_test_setup_teardown(an_instructor_opens_a_recording_of_the_catalog_by_its_id,
                                        setup, it_fixture_teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
