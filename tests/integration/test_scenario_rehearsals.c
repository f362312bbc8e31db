/*
 * test_scenario_rehearsals.c: every rehearsal of scenarios/ (docs/scenarios.md) through the
 * real crane-server with a real headless crane-client in every seat: the operators with
 * their reference scripts, the signal persons with theirs, an instructor watching. The
 * session runs 12 times faster than real time (crane-server and crane-client --time-scale
 * 12), which changes nothing in ticks. Each case checks that the lift completes (a
 * `complete` for every target), that the events a rehearsal must have came (the operator's
 * switches, every hand signal given before completion), that it touched nothing (no
 * `collision`, no LMI cut-out; a deadman is only reported), that every client saw the same
 * events in the same order, and that the server's recording of the session replays
 * bit-identically (crane-sim --replay checks the recorded state hashes, the switches
 * included).
 *
 * CTest label `scenario`. Every limit here only guards against a hang; the wall-clock
 * figures are printed, not checked.
 */
#include "harness.h"

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SCN CRANE_SOURCE_DIR "/scenarios/"
#define TIME_SCALE "12"
#define MAX_EV 512
#define MAX_SEATS 6

typedef struct {
    const char *role;   /* "operator", "signal", "instructor" */
    const char *crane;  /* operator: the crane id */
    const char *name;   /* display name and file name */
    const char *script; /* in scenarios/, or NULL */
    int signals;        /* signal person: hand signals its script gives before completion */
} seat_plan;

typedef struct {
    const char *name;        /* the scenario's file name without .json */
    int targets;             /* `complete` events expected */
    const char *switched[4]; /* `switched` events expected, as "crane b [count]" (count 1
                              * when absent), NULL-terminated */
    /* The operator's switches on time: "crane b t1 [t2 ...]", the script's times (s) of the
     * first, second, ... `switched` of that kind; each must come at tick join + t / dt, within
     * one input period (2 ticks), counted from the (only) operator's role_joined. */
    const char *switched_at[2];
    double sim_s;                /* about how long the reference lift takes in session time */
    const char *time_scale;      /* --time-scale of the server and the clients; NULL: 12 */
    int no_warning;              /* 1: not even an LMI warning (90 %) */
    const char *col_max;         /* a CSV column whose every row of every client must stay ... */
    double col_max_value;        /* ... at or below this (NULL: none) */
    const char *sync_a, *sync_b; /* two CSV columns (axes of two cranes) that must start */
    double sync_max_s;           /* moving within this many seconds of each other (NULL: none) */
    seat_plan seats[MAX_SEATS];
} rehearsal;

typedef struct {
    it_fixture fx;
    char data[320];
} fixture;

static int setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    if (!f)
        return -1;
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    fixture *f = *state;
    it_fixture_stop(&f->fx);
    free(f);
    return 0;
}

static int count_type(const it_event *ev, int n, const char *type, const char *a, const char *b)
{
    int k = 0;
    for (int i = 0; i < n; i++)
        if (strcmp(ev[i].type, type) == 0 && (!a || strcmp(ev[i].a, a) == 0) &&
            (!b || strcmp(ev[i].b, b) == 0))
            k++;
    return k;
}

static void print_file(const char *what, const char *path)
{
    char *t = it_read_file(path, NULL);
    fprintf(stderr, "--- %s (%s):\n%s\n", what, path, t ? t : "(missing)");
    free(t);
}

/* The single recording the server wrote into data/recordings, into out. */
static int find_recording(const char *data, char *out, size_t n)
{
    char dir[400];
    snprintf(dir, sizeof dir, "%s/recordings", data);
    DIR *d = opendir(dir);
    if (!d)
        return -1;
    int found = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        size_t l = strlen(e->d_name);
        if (l > 5 && strcmp(e->d_name + l - 5, ".crec") == 0) {
            snprintf(out, n, "%s/%s", dir, e->d_name);
            found++;
        }
    }
    closedir(d);
    return found == 1 ? 0 : -1;
}

/* The tick of the operators' script time 0, as the (last) operator's bot says it on stderr:
 * its first snapshot's, or with several cranes the crew's (docs/client.md, "Script time"). */
static unsigned script_zero(fixture *fp, const rehearsal *r)
{
    unsigned zero = 0;
    char path[512];
    for (int i = 0; i < MAX_SEATS && r->seats[i].role; i++)
        if (strcmp(r->seats[i].role, "operator") == 0) {
            it_client_file(path, sizeof path, fp->fx.dir, r->seats[i].name, "err");
            char *txt = it_read_file(path, NULL);
            const char *at = txt ? strstr(txt, "script time 0 at tick ") : NULL;
            if (!at || sscanf(at, "script time 0 at tick %u", &zero) != 1)
                fail_msg("%s: %s did not say its script's time 0", r->name, r->seats[i].name);
            free(txt);
        }
    return zero;
}

static void run_rehearsal(fixture *fp, const rehearsal *r)
{
#define f (*fp) /* the fixture the teardown stops, whatever fails */
    char scen[400];
    snprintf(scen, sizeof scen, SCN "%s.json", r->name);
    char tmpname[64];
    snprintf(tmpname, sizeof tmpname, "scenario-%s", r->name);
    /* The recordings go to a folder of their own, so the one this session wrote is the only
     * one there. */
    if (it_tmpdir(f.data, sizeof f.data, tmpname) != 0)
        fail_msg("cannot make a data folder");
    const char *scale = r->time_scale ? r->time_scale : TIME_SCALE;
    const char *args[] = {"--scenario", scen, "--time-scale", scale, "--data-dir", f.data, NULL};
    if (it_fixture_start(&f.fx, tmpname, args) != 0)
        fail_msg("crane-server did not start for %s", r->name);

    int n_seats = 0;
    while (n_seats < MAX_SEATS && r->seats[n_seats].role)
        n_seats++;
    /* Guards only: the session runs at 12x, the lifts take 1-7 minutes of session time.
     * A client's --duration goes by its own clock (wall time x 12), which runs ahead of a
     * server that falls behind: under ASan on the loaded machine one ran at about 5x, and
     * with twice the lift plus a minute the instructor left s1 at 93 s of session time,
     * before its 101 s completion. So four times the lift plus two minutes. */
    char duration[32];
    snprintf(duration, sizeof duration, "%.0f", r->sim_s * 4 + 120);
    double guard_s = (r->sim_s * 4 + 120) / 4.0 + 60.0; /* as if at 4x */
    pid_t pid[MAX_SEATS];
    char path[512], script[400];
    double t0 = it_now();
    /* Viewers and signal persons first, the operators last, so that every client sees the
     * whole lift; the operators' scripts start at their joins. */
    for (int pass = 0; pass < 2; pass++)
        for (int i = 0; i < n_seats; i++) {
            const seat_plan *sp = &r->seats[i];
            int is_op = strcmp(sp->role, "operator") == 0;
            if (is_op != pass)
                continue;
            const char *code = it_server_code(&f.fx.srv, sp->role, sp->crane);
            if (!code)
                fail_msg("%s: no %s seat%s%s", r->name, sp->role, sp->crane ? " for " : "",
                         sp->crane ? sp->crane : "");
            const char *extra[16] = {"--time-scale", scale, "--duration", duration,
                                     "--linger",     "0.5", "--rate",     "5"};
            int ne = 8;
            if (sp->script) {
                snprintf(script, sizeof script, SCN "%s", sp->script);
                extra[ne++] = "--script";
                extra[ne++] = script;
            }
            extra[ne] = NULL;
            pid[i] = it_client_start(&f.fx.ps, f.fx.srv.port, code, sp->name, f.fx.dir, extra);
            assert_in_range(pid[i], 1, INT32_MAX);
            it_client_file(path, sizeof path, f.fx.dir, sp->name, "err");
            if (!it_file_wait_for(path, "joined session", 30.0)) {
                print_file(sp->name, path);
                fail_msg("%s: %s did not join", r->name, sp->name);
            }
        }
    for (int i = 0; i < n_seats; i++) {
        int st = it_wait(&f.fx.ps, pid[i], guard_s);
        if (st != 0) {
            it_client_file(path, sizeof path, f.fx.dir, r->seats[i].name, "err");
            print_file(r->seats[i].name, path);
            fail_msg("%s: %s exited with %d", r->name, r->seats[i].name, st);
        }
    }
    double wall = it_now() - t0;

    /* Events: consecutive seqs; from the first seq every client had, the lists are the
     * same up to the last `complete`. */
    static it_event ev[MAX_SEATS][MAX_EV];
    int n[MAX_SEATS] = {0}, last_done[MAX_SEATS] = {0};
    for (int i = 0; i < n_seats; i++) {
        it_client_file(path, sizeof path, f.fx.dir, r->seats[i].name, "jsonl");
        n[i] = it_read_events(path, ev[i], MAX_EV);
        assert_in_range(n[i], 1, MAX_EV - 1);
        for (int k = 1; k < n[i]; k++)
            assert_int_equal(ev[i][k].seq, ev[i][k - 1].seq + 1);
        last_done[i] = -1;
        for (int k = 0; k < n[i]; k++)
            if (strcmp(ev[i][k].type, "complete") == 0)
                last_done[i] = k;
        if (count_type(ev[i], n[i], "complete", NULL, NULL) != r->targets) {
            print_file(r->seats[i].name, path);
            fail_msg("%s: %s saw %d complete events, expected %d", r->name, r->seats[i].name,
                     count_type(ev[i], n[i], "complete", NULL, NULL), r->targets);
        }
    }
    int start[MAX_SEATS] = {0};
    const it_event *lists[MAX_SEATS];
    for (int i = 0; i < n_seats; i++)
        lists[i] = ev[i];
    char why[512];
    int len = it_events_agree(lists, last_done, n_seats, start, why, sizeof why);
    if (len < 0)
        fail_msg("%s: the clients saw different events: %s", r->name, why);
    const it_event *evs = &ev[0][start[0]];
    assert_int_equal(count_type(evs, len, "collision", NULL, NULL), 0);
    assert_int_equal(count_type(evs, len, "overload_cutout", NULL, NULL), 0);
    if (r->no_warning)
        assert_int_equal(count_type(evs, len, "overload_warning", NULL, NULL), 0);
    /* A deadman (250 ms of wall time without input: a client process the shared machine
     * did not run) is reported, not failed: the reference must complete through it. */
    if (count_type(evs, len, "deadman", NULL, NULL) > 0)
        fprintf(stderr, "%s: %d deadman events (a stalled client)\n", r->name,
                count_type(evs, len, "deadman", NULL, NULL));
    for (int k = 0; k < 4 && r->switched[k]; k++) {
        char crane[32], b[48];
        int want = 1;
        if (sscanf(r->switched[k], "%31s %47s %d", crane, b, &want) < 2)
            fail_msg("bad expectation '%s'", r->switched[k]);
        if (count_type(evs, len, "switched", crane, b) != want)
            fail_msg("%s: expected %d 'switched %s %s', got %d", r->name, want, crane, b,
                     count_type(evs, len, "switched", crane, b));
    }
    /* Ticked input (docs/protocol.md 4.4): the operator's script acts at its own times in
     * ticks, however late the loaded machine ran the bot. The times are the script file's,
     * time 0 the tick the operator's bot says (its first snapshot's). */
    for (int k = 0; k < 2 && r->switched_at[k]; k++) {
        char crane[32], b[48];
        int off = 0;
        if (sscanf(r->switched_at[k], "%31s %47s %n", crane, b, &off) < 2)
            fail_msg("bad expectation '%s'", r->switched_at[k]);
        unsigned zero_tick = script_zero(&f, r);
        const char *p = r->switched_at[k] + off;
        int nth = 0;
        for (double t; sscanf(p, "%lf%n", &t, &off) == 1; p += off, nth++) {
            int seen = 0, at = -1;
            for (int i = 0; i < len && at < 0; i++)
                if (strcmp(evs[i].type, "switched") == 0 && strcmp(evs[i].a, crane) == 0 &&
                    strcmp(evs[i].b, b) == 0 && seen++ == nth)
                    at = i;
            assert_int_not_equal(at, -1);
            /* The frame meant for tick k carries the script at (k + 1/2) dt (crane-sim's
             * sampling): the first at or after t is tick ceil(t / dt - 1/2), or the one after it
             * when the bot's frames fall on the other ticks. */
            double due = ceil(t * 120.0 - 0.5);
            double got = (double)evs[at].tick - (double)zero_tick;
            fprintf(stderr, "%s: %s %s at %.2f s: tick %.0f after the script's time 0 (due %.0f)\n",
                    r->name, crane, b, t, got, due);
            assert_in_range((uint64_t)got, (uint64_t)due, (uint64_t)due + 2);
        }
    }
    /* The operators joined last: the first seat (the instructor, who joined first) saw
     * each of them join (with two operators the common list starts at the last one's). A
     * signal person's own list has every signal it gave before the lift completed (it
     * joined before it gave any). */
    for (int i = 0; i < n_seats; i++) {
        const seat_plan *sp = &r->seats[i];
        if (strcmp(sp->role, "operator") == 0)
            assert_int_equal(count_type(ev[0], last_done[0] + 1, "role_joined", sp->name, NULL), 1);
        if (strcmp(sp->role, "signal") == 0)
            assert_int_equal(count_type(ev[i], last_done[i] + 1, "signal", sp->name, NULL),
                             sp->signals);
    }
    if (r->col_max)
        for (int i = 0; i < n_seats; i++) {
            it_csv csv;
            it_client_file(path, sizeof path, f.fx.dir, r->seats[i].name, "csv");
            assert_int_equal(it_csv_read(path, &csv), 0);
            int col = it_csv_col(&csv, r->col_max);
            assert_int_not_equal(col, -1);
            assert_in_range(csv.n_rows, 10, 1000000);
            double hi = -INFINITY;
            for (int k = 0; k < csv.n_rows; k++)
                hi = fmax(hi, it_csv_at(&csv, k, col));
            it_csv_free(&csv);
            if (!(hi <= r->col_max_value))
                fail_msg("%s: %s of %s reached %.4f (at most %.4f)", r->name, r->col_max,
                         r->seats[i].name, hi, r->col_max_value);
        }
    if (r->sync_a)
        for (int i = 0; i < n_seats; i++) {
            it_csv csv;
            it_client_file(path, sizeof path, f.fx.dir, r->seats[i].name, "csv");
            assert_int_equal(it_csv_read(path, &csv), 0);
            int ca = it_csv_col(&csv, r->sync_a), cb = it_csv_col(&csv, r->sync_b);
            int ct = it_csv_col(&csv, "t");
            assert_int_not_equal(ca, -1);
            assert_int_not_equal(cb, -1);
            assert_int_not_equal(ct, -1);
            assert_in_range(csv.n_rows, 10, 1000000);
            /* When each first moved 5 mm from where it was in the first row. */
            double ta = NAN, tb = NAN;
            for (int k = 0; k < csv.n_rows; k++) {
                if (isnan(ta) && fabs(it_csv_at(&csv, k, ca) - it_csv_at(&csv, 0, ca)) > 0.005)
                    ta = it_csv_at(&csv, k, ct);
                if (isnan(tb) && fabs(it_csv_at(&csv, k, cb) - it_csv_at(&csv, 0, cb)) > 0.005)
                    tb = it_csv_at(&csv, k, ct);
            }
            it_csv_free(&csv);
            if (i == 0)
                fprintf(stderr, "%s: %s started at %.3f s, %s at %.3f s\n", r->name, r->sync_a, ta,
                        r->sync_b, tb);
            if (!(fabs(ta - tb) <= r->sync_max_s))
                fail_msg("%s: %s of %s started at %.3f s, %s at %.3f s (at most %.2f s apart)",
                         r->name, r->sync_a, r->seats[i].name, ta, r->sync_b, tb, r->sync_max_s);
        }
    uint32_t done_tick = ev[0][last_done[0]].tick, op_tick = script_zero(&f, r);
    fprintf(stderr,
            "%s: complete at tick %u, %.2f s of the operators' script time, %.1f s wall "
            "(%.1fx real time)\n",
            r->name, (unsigned)done_tick, (double)(done_tick - op_tick) / 120.0, wall,
            (double)done_tick / 120.0 / wall);

    /* The recording replays bit-identically: crane-sim exits 1 on a stored hash that the
     * re-simulation does not reproduce. */
    assert_int_equal(it_server_stop(&f.fx.ps, &f.fx.srv, 10.0), 0);
    char rec[512], bin[512], out[512], err[512];
    /* How the operators' ticked frames came (printed, not checked: how late a loaded machine
     * ran a bot is no property of the code). */
    snprintf(err, sizeof err, "%s/server.err", f.fx.dir);
    char *log = it_read_file(err, NULL);
    for (char *line = log ? strtok(log, "\n") : NULL; line; line = strtok(NULL, "\n"))
        if (strstr(line, "ticked frames applied"))
            fprintf(stderr, "%s: %s\n", r->name, line);
    free(log);
    if (find_recording(f.data, rec, sizeof rec) != 0)
        fail_msg("%s: no single recording in %s/recordings", r->name, f.data);
    it_bin(bin, sizeof bin, "crane-sim");
    snprintf(out, sizeof out, "%s/replay.jsonl", f.fx.dir);
    snprintf(err, sizeof err, "%s/replay.err", f.fx.dir);
    const char *argv[] = {bin, "--replay", rec, "--events", out, NULL};
    pid_t rp = it_spawn(&f.fx.ps, argv, NULL, err);
    assert_in_range(rp, 1, INT32_MAX);
    int st = it_wait(&f.fx.ps, rp, 120.0);
    if (st != 0)
        print_file("crane-sim --replay", err);
    assert_int_equal(st, 0);
    static it_event rev[MAX_EV * 2];
    int rn = it_read_events(out, rev, MAX_EV * 2);
    assert_int_equal(count_type(rev, rn, "complete", NULL, NULL), r->targets);
    for (int k = 0; k < 4 && r->switched[k]; k++) {
        char crane[32], b[48];
        int want = 1;
        sscanf(r->switched[k], "%31s %47s %d", crane, b, &want);
        assert_int_equal(count_type(rev, rn, "switched", crane, b), want);
    }
#undef f
}

static const rehearsal S2 = {
    .name = "s2-gantry-setdown",
    .targets = 1,
    .sim_s = 105,
    .seats = {{"instructor", NULL, "instructor", NULL, 0},
              {"signal", NULL, "ground", "s2-gantry-setdown.signal.script", 6},
              {"operator", "G", "operator", "s2-gantry-setdown.script", 0}},
};

static const rehearsal S3 = {
    .name = "s3-offshore-transfer",
    .targets = 1,
    .switched = {"KB heave=winch", NULL},
    .switched_at = {"KB heave=winch 1", NULL},
    .sim_s = 60,
    .seats = {{"instructor", NULL, "instructor", NULL, 0},
              {"signal", NULL, "banksman", "s3-offshore-transfer.signal.script", 3},
              {"operator", "KB", "operator", "s3-offshore-transfer.script", 0}},
};

/* Seed 003's crane lands on its own heaving deck: the winch compensation holds the basket
 * still over the quay while it is hoisted clear, is switched off one heave period later
 * (the basket then rides with the vessel), and the basket is slewed 180 deg and set on the
 * deck spot, a target on the deck (on_deck) that heaves with it. */
static const rehearsal S5 = {
    .name = "s5-knuckle-heave",
    .targets = 1,
    .switched = {"KB heave=winch", "KB heave=off", NULL},
    .switched_at = {"KB heave=winch 1", "KB heave=off 11"},
    .sim_s = 90,
    .seats = {{"instructor", NULL, "instructor", NULL, 0},
              {"signal", NULL, "banksman", "s5-knuckle-heave.signal.script", 5},
              {"operator", "KB", "operator", "s5-knuckle-heave.script", 0}},
};

static void the_knuckle_boom_lands_the_basket_on_its_own_heaving_deck(void **state)
{
    run_rehearsal(*state, &S5);
}

/* Seed 001's tandem lift: two operators on one lift plan (each plays its own crane's
 * lines), a lift director signalling both cranes and each one ("to A"); in a session of
 * two cranes every script's clock starts when the crew is complete, so the two hoists lift
 * together and the girder stays level on its way onto the piers. */
/* The two operators' scripts run on one clock (the crew's): their hoists start within
 * 0.3 s of each other (through the server 1-2 snapshot intervals). Timed from each one's
 * own join (0.8-1 s apart in these runs) they do not. Not a check of level lifting: a
 * client the loaded machine does not run for 0.1 s holds its lever 1.2 s of session time
 * longer (docs/scenarios.md), so the landing is made robust instead (a long slow
 * set-down that slackens both slings whichever lands first). */
static const rehearsal S1 = {
    .name = "s1-tandem-beam",
    .targets = 1,
    .sim_s = 80,
    .sync_a = "A.hoist",
    .sync_b = "B.hoist",
    .sync_max_s = 0.3,
    .seats = {{"instructor", NULL, "instructor", NULL, 0},
              {"signal", NULL, "director", "s1-tandem-beam.director.script", 10},
              {"operator", "A", "operator_a", "s1-tandem-beam.script", 0},
              {"operator", "B", "operator_b", "s1-tandem-beam.script", 0}},
};

static void the_two_cranes_set_the_girder_on_its_piers_level(void **state)
{
    run_rehearsal(*state, &S1);
}

/* Seed 000's erection cycle: three members from the storage onto the frame, one after
 * another, the empty hook back on the fast gear after each of the first two (the third
 * completes the task before its trip home). Its timed 400 s reference needs the script's
 * clock to be the session's tick (client/headless.c: on the estimated server clock a
 * loaded machine ran its commands early and set 2 of 3 members in 2 of 5 runs) and its
 * levers to act on their ticks (ticked input: a bot the machine held up for 0.1 s held its
 * lever 1.2 s of session time too long and missed the third hook-on now and then). The
 * switch times are those of s0-tower-erection.script. */
static const rehearsal S0 = {
    .name = "s0-tower-erection",
    .targets = 3,
    .switched = {"TC1 hoist_fast=on 2", "TC1 hoist_fast=off 2", NULL},
    .switched_at = {"TC1 hoist_fast=on 87.32 241.30", "TC1 hoist_fast=off 145.05 302.95"},
    .sim_s = 390,
    .seats = {{"instructor", NULL, "instructor", NULL, 0},
              {"signal", NULL, "storage", "s0-tower-erection.ground.script", 15},
              {"signal", NULL, "frame", "s0-tower-erection.frame.script", 15},
              {"operator", "TC1", "operator", "s0-tower-erection.script", 0}},
};

static void the_tower_crane_sets_three_members_on_the_frame_one_after_another(void **state)
{
    run_rehearsal(*state, &S0);
}

/* Seed 004's critical lift: 88.4 % of chart all the way (89.9 % at the pick's overshoot in
 * crane-sim), the module turned 90 deg with the rotator on the swing and set between the
 * units. */
static const rehearsal S4 = {
    .name = "s4-lr1600-critical-lift",
    .targets = 1,
    .sim_s = 430,
    .seats = {{"instructor", NULL, "instructor", NULL, 0},
              {"signal", NULL, "ground", "s4-lr1600-critical-lift.ground.script", 4},
              {"signal", NULL, "platform", "s4-lr1600-critical-lift.platform.script", 3},
              {"operator", "LR1600", "operator", "s4-lr1600-critical-lift.script", 0}},
};

static void the_lr1600_sets_the_module_between_the_units_at_88_percent(void **state)
{
    run_rehearsal(*state, &S4);
}

/* The ball weaves through the zig-zag corridor (a slew at one radius hits 21 poles), and
 * the chain end (0.25 m, resting at z 0.175 on the start circle's 5 cm pad) keeps
 * touching the ground the whole way: its centre never rises above 0.25 m (its bottom
 * within 0.125 m of the ground). */
static const rehearsal NCCCO = {
    .name = "nccco-practice",
    .targets = 1,
    .sim_s = 190,
    .col_max = "chain.z",
    .col_max_value = 0.25,
    .seats = {{"instructor", NULL, "instructor", NULL, 0},
              {"signal", NULL, "examiner", "nccco-practice.signal.script", 5},
              {"operator", "MC", "operator", "nccco-practice.script", 0}},
};

static void the_chain_is_dragged_through_the_nccco_corridor_touching_nothing(void **state)
{
    run_rehearsal(*state, &NCCCO);
}

static void the_gantry_sets_10_t_down_12_m_along_its_rails(void **state)
{
    run_rehearsal(*state, &S2);
}

static void the_knuckle_boom_lands_10_t_from_the_heaving_vessel_on_the_quay(void **state)
{
    run_rehearsal(*state, &S3);
}

/* Every rehearsal, with its test. CTest runs each as an entry of its own (ctest -L scenario:
 * test_scenario_rehearsals.NAME, tests/CMakeLists.txt), so that two run side by side with
 * ctest -j2 instead of one 115 s entry that the suite's tail waits for. */
static const struct {
    const rehearsal *r;
    CMUnitTestFunction fn;
    const char *fn_name;
} CASES[] = {
#define CASE(r, fn)                                                                                \
    {                                                                                              \
        &r, fn, #fn                                                                                \
    }
    CASE(S2, the_gantry_sets_10_t_down_12_m_along_its_rails),
    CASE(S3, the_knuckle_boom_lands_10_t_from_the_heaving_vessel_on_the_quay),
    CASE(NCCCO, the_chain_is_dragged_through_the_nccco_corridor_touching_nothing),
    CASE(S4, the_lr1600_sets_the_module_between_the_units_at_88_percent),
    CASE(S0, the_tower_crane_sets_three_members_on_the_frame_one_after_another),
    CASE(S5, the_knuckle_boom_lands_the_basket_on_its_own_heaving_deck),
    CASE(S1, the_two_cranes_set_the_girder_on_its_piers_level),
#undef CASE
};
#define N_CASES (sizeof CASES / sizeof CASES[0])

/* CRANE_TEST_CASES (from tests/CMakeLists.txt, ','-separated) has name as an entry. */
static int registered(const char *name)
{
#ifdef CRANE_TEST_CASES
    const char *list = CRANE_TEST_CASES;
    size_t n = strlen(name);
    for (const char *p = list; *p;) {
        const char *end = strchr(p, ',');
        size_t l = end ? (size_t)(end - p) : strlen(p);
        if (l == n && strncmp(p, name, n) == 0)
            return 1;
        p += l + (end != NULL);
    }
    return 0;
#else
    (void)name;
    return 1;
#endif
}

/* No argument: every rehearsal. An argument: the rehearsal of that scenario name
 * (`build/bin/test_scenario_rehearsals s0-tower-erection`, as CTest runs it), or the cases
 * whose function names match it as a cmocka filter ('*' a wildcard: '*tower*'); an argument
 * that names nothing is an error (exit 2), so that a CTest entry cannot pass by running
 * nothing. A rehearsal missing from CTest's list fails every run. */
int main(int argc, char **argv)
{
    int missing = 0;
    for (size_t i = 0; i < N_CASES; i++)
        if (!registered(CASES[i].r->name)) {
            fprintf(stderr,
                    "%s: rehearsal %s is not in CRANE_TEST_CASES of tests/CMakeLists.txt "
                    "(CTest would not run it)\n",
                    argv[0], CASES[i].r->name);
            missing++;
        }
    if (missing)
        return 2;
    struct CMUnitTest tests[N_CASES];
    size_t n = 0;
    for (size_t i = 0; i < N_CASES; i++)
        if (argc < 2 || strcmp(argv[1], CASES[i].r->name) == 0)
            tests[n++] = (struct CMUnitTest){CASES[i].fn_name, CASES[i].fn, setup, teardown, NULL};
    if (argc > 1 && n == 0) {
        if (!strchr(argv[1], '*')) {
            fprintf(stderr, "%s: no rehearsal is named '%s'; the rehearsals:", argv[0], argv[1]);
            for (size_t i = 0; i < N_CASES; i++)
                fprintf(stderr, " %s", CASES[i].r->name);
            fprintf(stderr, "\n");
            return 2;
        }
        cmocka_set_test_filter(argv[1]);
        for (size_t i = 0; i < N_CASES; i++)
            tests[n++] = (struct CMUnitTest){CASES[i].fn_name, CASES[i].fn, setup, teardown, NULL};
    }
    const char *group = argc > 1 ? argv[1] : "test_scenario_rehearsals";
    return _cmocka_run_group_tests(group, tests, n, NULL, NULL);
}
