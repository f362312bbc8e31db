/*
 * headless.c: crane-client --headless, a bot without a window. It joins through the client
 * core, plays a script in server time (an operator's levers, a signal person's hand
 * signals), writes the session's events as JSON lines and the interpolated state as CSV,
 * and stops when the task completes, the duration or the script is over, or the session
 * fails (the exit status says how; app.h). An instructor's script sends its commands
 * (wind, gusts, faults, pause, resume, reset) on the time since the join, and the admin's
 * opens and ends sessions, printing the seat lines of each session it opened on stdout.
 *
 * Setup allocates (the client, the script); the loop does not. SIGINT and SIGTERM are
 * blocked and polled with sigpending(), so a stop request is handled between two
 * iterations without a handler or a global flag.
 */
#define _POSIX_C_SOURCE 200809L /* sigprocmask, sigpending */

#include "app.h"
#include "client.h"

#include <errno.h>
#include <stdint.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_SIGNALS_PER_STEP 16
/* An operator's script sends its levers this far ahead (wall seconds, so N times as much
 * session time at --time-scale N), ticked for the tick they are meant for: a bot the machine
 * does not run for up to this long still moves its crane on time. Below the server's deadman
 * time (250 ms, 1 s of wall time at N > 1), which bounds how far ahead it takes them. */
#define PLAN_LEAD_WALL_S 0.2
#define PLAN_MAX_FRAMES 200 /* and never more frames ahead than this (CL_INPUT_PLAN) */
/* How long an admin's open waits for its session before the script goes on. */
#define OPEN_WAIT_S 3.0

typedef struct {
    const app_options *o;
    cl_client *cl;
    FILE *events, *csv;
    char *script_text;
    size_t script_len;
    script sc;
    int have_script;
    double script_t;
    double next_row;
    int caught_up;      /* the CATCH_UP after the welcome has been reported */
    int complete;       /* every target of the scenario is complete */
    int n_complete;     /* `complete` events so far */
    double complete_at;
    double joined_at;
    /* The script's clock: its time 0 is crew_tick (see play_script); last_operator_join
     * is the newest operator join seen, our own join until another comes. */
    int have_crew;
    uint32_t crew_tick, last_operator_join;
    /* An operator's plan: the tick of the next frame to queue (valid once planning), and
     * the script's end time (INFINITY without an end line). */
    int planning;
    uint32_t plan_tick;
    double end_t;
    uint64_t n_lagged; /* events that arrived with the server clock running */
    double event_lag_max, event_lag_sum; /* server time now - event time, at arrival */
    proto_view view;
    /* Instructor and admin scripts: the next command to send, and the admin's sessions. */
    int icmd_next;
    int open_pending;          /* an ICMD_OPEN_SESSION went out, its info has not come */
    uint32_t info_gen;         /* the infos seen when it went out */
    double open_sent_at;
    uint32_t opened_session;   /* the last session this admin opened (0: none) */
} bot;

static FILE *open_output(const char *path, const char *what)
{
    if (strcmp(path, "-") == 0)
        return stdout;
    FILE *f = fopen(path, "w");
    if (!f)
        fprintf(stderr, "crane-client: cannot write %s '%s': %s\n", what, path, strerror(errno));
    return f;
}

static int close_output(FILE *f, const char *path, const char *what)
{
    if (!f)
        return 0;
    int bad = ferror(f);
    bad |= (f == stdout ? fflush(f) : fclose(f)) != 0;
    if (bad) {
        fprintf(stderr, "crane-client: error writing %s '%s'\n", what, path);
        return -1;
    }
    return 0;
}

static const char *reject_name(int reason)
{
    switch (reason) {
    case REJECT_BAD_CODE:
        return "bad_code";
    case REJECT_SEAT_TAKEN:
        return "seat_taken";
    case REJECT_VERSION:
        return "version";
    case REJECT_SERVER_FULL:
        return "server_full";
    case REJECT_MALFORMED:
        return "malformed";
    case REJECT_KICKED:
        return "kicked";
    case REJECT_SHUTDOWN:
        return "shutdown";
    case REJECT_SESSION_ENDED:
        return "session_ended";
    case REJECT_RATE_LIMITED:
        return "rate_limited";
    case REJECT_TAKEN_OVER:
        return "taken_over";
    }
    return "unknown";
}

/* First moment after the welcome: parse the script against the session's scenario, write
 * the CSV header. Returns 0 or an APP_EXIT_* status. */
static int on_joined(bot *b)
{
    const scenario *s = cl_client_scenario(b->cl);
    const cl_welcome *w = cl_client_welcome(b->cl);
    b->joined_at = cl_client_now(b->cl);
    b->next_row = b->joined_at;
    b->last_operator_join = w->tick;
    if (!b->o->quiet) {
        fprintf(stderr, "crane-client: joined session %u as %s", (unsigned)w->session_id,
                proto_role_name(w->role));
        if (w->crane >= 0)
            fprintf(stderr, " of crane %s", s->cranes[w->crane].id);
        fprintf(stderr, " (client %u, tick %u, %d Hz ticks, %d Hz snapshots, scenario \"%s\")\n",
                (unsigned)w->client_id, (unsigned)w->tick, w->tick_hz, w->snapshot_hz, s->name);
    }
    if (b->script_text) {
        char err[512];
        if (script_parse(&b->sc, b->script_text, b->script_len, b->o->script_path, s, err,
                         sizeof err) != 0) {
            fprintf(stderr, "crane-client: %s\n", err);
            return APP_EXIT_RUNTIME;
        }
        b->have_script = 1;
        b->end_t = b->sc.n > 0 && b->sc.cmd[b->sc.n - 1].kind == SCMD_END
                       ? b->sc.cmd[b->sc.n - 1].t
                       : INFINITY;
    }
    if (w->role == ROLE_OPERATOR && w->crane >= 0) {
        /* The knobs start where the scenario does, so the first input (sent before the
         * script plays) changes nothing; a script starts there too. */
        crane_input in;
        memset(&in, 0, sizeof in);
        in.switches = script_initial_switches(s, w->crane);
        cl_client_set_input(b->cl, &in);
    }
    if (b->csv && cl_csv_header(b->csv, s) != 0)
        return APP_EXIT_RUNTIME;
    return 0;
}

static int write_row(bot *b)
{
    double rt = 0;
    if (cl_client_view(b->cl, &b->view, &rt) != 0)
        return 0;
    int r = cl_csv_row(b->csv, cl_client_scenario(b->cl), &b->view, rt, cl_client_now(b->cl));
    fflush(b->csv);
    return r;
}

/* The server's CATCH_UP (what happened before the join), once, before the events that
 * follow it: a line on stderr, and the targets already done count towards the task. */
static void report_catch_up(bot *b)
{
    const msg_catch_up *cu = cl_client_catch_up(b->cl);
    if (b->caught_up || !cu)
        return;
    b->caught_up = 1;
    const scenario *sc = cl_client_scenario(b->cl);
    char done[SIM_MAX_TARGETS * SIM_ID_LEN + 8] = "";
    int n_done = 0, loads = 0;
    for (int i = 0; i < cu->n_targets && i < sc->n_targets; i++) {
        loads += sc->targets[i].load >= 0;
        if (!(cu->done >> i & 1u))
            continue;
        n_done += sc->targets[i].load >= 0;
        size_t k = strlen(done);
        snprintf(done + k, sizeof done - k, "%s%s", k ? " " : "", sc->targets[i].id);
    }
    b->n_complete = n_done;
    if (b->o->quiet)
        return;
    fprintf(stderr, "crane-client: catch-up at tick %u: ", (unsigned)cu->tick);
    if (cu->flags & PROTO_CU_SIGNAL)
        fprintf(stderr, "signal %s%s from %s at tick %u (%s)", sim_signal_name(cu->signal),
                cu->flags & PROTO_CU_SLOWLY ? " MOVE_SLOWLY" : "", cu->signaller,
                (unsigned)cu->signal_tick,
                cu->flags & PROTO_CU_ANSWERED ? "answered" : "not answered");
    else
        fprintf(stderr, "no signal");
    fprintf(stderr, "; targets done: %s (%d of %d)%s\n", n_done ? done : "none", n_done, loads,
            cu->flags & PROTO_CU_COMPLETE ? "; task complete" : "");
}

static int drain_events(bot *b)
{
    report_catch_up(b);
    const cl_welcome *w = cl_client_welcome(b->cl);
    msg_event e;
    while (cl_client_next_event(b->cl, &e)) {
        /* The server clock starts with the first snapshot (not the welcome): an event that
         * comes before it has no lag to measure. */
        if (cl_client_latest(b->cl)) {
            double lag = cl_client_server_time(b->cl) - (double)e.tick * w->dt;
            if (lag > b->event_lag_max)
                b->event_lag_max = lag;
            b->event_lag_sum += lag;
            b->n_lagged++;
        }
        if (b->events && cl_event_json(b->events, &e, w->dt) != 0)
            return APP_EXIT_RUNTIME;
        if (e.type == PEV_ROLE_JOINED && strncmp(e.b, "operator/", 9) == 0)
            b->last_operator_join = e.tick;
        /* A task of several lifts (one target each) is complete with the last of them. */
        if (e.type == PEV_SIM_BASE + EV_COMPLETE && !b->complete) {
            const scenario *sc = cl_client_scenario(b->cl);
            int targets = 0;
            for (int i = 0; i < sc->n_targets; i++)
                targets += sc->targets[i].load >= 0;
            b->n_complete++;
            b->complete = b->n_complete >= targets;
            if (b->complete)
                b->complete_at = cl_client_now(b->cl);
            if (!b->o->quiet)
                fprintf(stderr, "crane-client: %s: %s on %s at tick %u (%d of %d)\n",
                        b->complete ? "task complete" : "lift complete", e.a, e.b,
                        (unsigned)e.tick, b->n_complete, targets);
        }
    }
    /* Flushed per batch: tests and tools read the file while the bot runs. */
    if (b->events)
        fflush(b->events);
    return 0;
}

/* 1 when every crane of the scenario has an operator in the roster; with one crane, at
 * once (time 0 is the join, see play_script). */
static int crew_complete(bot *b)
{
    const scenario *s = cl_client_scenario(b->cl);
    if (s->n_cranes < 2)
        return 1;
    const msg_roster *r = cl_client_roster(b->cl, NULL);
    for (int c = 0; c < s->n_cranes; c++) {
        int manned = 0;
        for (int i = 0; i < r->n && !manned; i++)
            manned = r->c[i].role == ROLE_OPERATOR && r->c[i].crane == c;
        if (!manned)
            return 0;
    }
    return 1;
}

/* An operator's levers, queued ahead for the ticks they are meant for (cl_client_queue_input):
 * one frame per input period up to PLAN_LEAD_WALL_S ahead of the server's tick, each sampled
 * in the middle of its first step as crane-sim samples every step. The script's levers are a
 * function of its time alone (docs/script-format.md, "Playback"), so sampling them ahead
 * gives what playing them then would.
 *
 * The server's tick is the newer of the newest snapshot's and the estimate of the server's
 * clock: a still scene gets a snapshot only every 250 ms (docs/protocol.md 6.4), and a lead
 * counted from the snapshots alone then ran out between two of them at 1x, and the deadman
 * released the levers. The estimate may run ahead of a server that fell behind, so it counts
 * for at most half a lead past the snapshot; the server drops a frame further ahead than its
 * deadman time (the next messages repeat it). */
static void plan_levers(bot *b, uint32_t latest_tick)
{
    const cl_welcome *w = cl_client_welcome(b->cl);
    double k = b->o->time_scale > 0 ? b->o->time_scale : 1.0;
    double period = 1.0 / (w->tick_hz > 0 ? w->tick_hz : 60);
    uint32_t step = (uint32_t)fmax(1.0, round(period / w->dt));
    uint32_t lead = step * (uint32_t)fmin(PLAN_LEAD_WALL_S * k / period, PLAN_MAX_FRAMES);
    double est = floor(cl_client_server_time(b->cl) / w->dt);
    uint32_t now = latest_tick;
    if (est > (double)latest_tick)
        now = est < (double)latest_tick + lead / 2 ? (uint32_t)est : latest_tick + lead / 2;
    uint32_t horizon = now + lead;
    if (!b->planning) {
        b->planning = 1;
        b->plan_tick = latest_tick > b->crew_tick ? latest_tick : b->crew_tick;
    }
    while ((int32_t)(horizon - b->plan_tick) >= 0) {
        double t = (double)((int64_t)b->plan_tick - (int64_t)b->crew_tick) * w->dt + 0.5 * w->dt;
        world_inputs in;
        memset(&in, 0, sizeof in);
        script_play(&b->sc, t, &in, NULL, NULL, 0);
        if (cl_client_queue_input(b->cl, &in.crane[w->crane], b->plan_tick) != 0)
            break; /* the queue is full: the rest next time */
        b->plan_tick += step;
    }
}

/* Plays the script up to the session time of the newest snapshot, counted from the tick at
 * which the crew became complete (an operator's levers and switches are queued ahead of it,
 * for the ticks they are meant for: plan_levers()). Returns 1 when the script has ended.
 *
 * The script's clock is the session's own tick, not the estimate of the server's clock
 * (cl_client_server_time(): the local clock minus an offset that follows the snapshots'
 * arrivals slowly). A server that falls behind its --time-scale on a loaded machine
 * (ticks owed and caught up, or skipped) leaves that estimate running ahead of the
 * session, so a timed script ran its commands early by as much as a second of session
 * time at 12x, and an open-loop lift landed off its target. The newest snapshot's tick is
 * where the world is: a hand signal then goes out a snapshot interval and the trip to the
 * server later than in crane-sim, the same every run; an operator's command acts at its own
 * tick, as in crane-sim from the join. Before the first snapshot nothing
 * plays; a paused session's tick stands still and so does the script.
 *
 * Time 0 is the tick of the first snapshot after the join (the first tick the bot can act
 * on: a bot the loaded machine ran late after its welcome lost the start of its script when
 * time 0 was the welcome's tick). With several cranes it is the tick of the join that
 * completed the crew instead (the role_joined of the last operator: the same tick in every
 * client's events, and its own welcome's tick for that operator), so the two operators and
 * the lift director of a tandem lift run their scripts on one clock, however far apart they
 * joined; until every crane has its operator nothing plays. The bot says on stderr which
 * tick its time 0 is. */
static int play_script(bot *b)
{
    const cl_welcome *w = cl_client_welcome(b->cl);
    const proto_state *latest = cl_client_latest(b->cl);
    if (!b->have_crew && latest && crew_complete(b)) {
        b->have_crew = 1;
        b->crew_tick =
            cl_client_scenario(b->cl)->n_cranes < 2 ? latest->tick : b->last_operator_join;
        if (!b->o->quiet)
            fprintf(stderr, "crane-client: script time 0 at tick %u\n", (unsigned)b->crew_tick);
    }
    if (!latest || !b->have_crew || (int64_t)latest->tick < (int64_t)b->crew_tick)
        return 0;
    double t = (double)((int64_t)latest->tick - (int64_t)b->crew_tick) * w->dt;
    if (w->role == ROLE_OPERATOR && w->crane >= 0) {
        plan_levers(b, latest->tick);
        return t >= b->end_t;
    }
    /* script_play rewinds on an earlier time, which would repeat hand signals. */
    if (t < b->script_t)
        t = b->script_t;
    b->script_t = t;
    script_cmd sigs[MAX_SIGNALS_PER_STEP];
    int n = script_play(&b->sc, t, NULL, NULL, sigs, MAX_SIGNALS_PER_STEP);
    if (w->role == ROLE_SIGNAL)
        for (int i = 0; i < n; i++)
            cl_client_send_signal_to(b->cl, sigs[i].axis, sigs[i].on, sigs[i].crane);
    return b->sc.ended;
}

/* The admin's newly opened session: its seat lines on stdout, as crane-server prints them. */
static void print_opened(bot *b)
{
    uint32_t gen;
    const msg_session_info *in = cl_client_session_info(b->cl, 0, &gen);
    if (b->open_pending && cl_client_now(b->cl) - b->open_sent_at > OPEN_WAIT_S) {
        /* Refused (not the admin, no such file: the server's log says which). */
        fprintf(stderr, "crane-client: no session was opened within %.0f s\n", OPEN_WAIT_S);
        b->open_pending = 0;
    }
    if (!b->open_pending || gen == b->info_gen || !in)
        return;
    b->open_pending = 0;
    b->opened_session = in->session_id;
    for (int i = 0; i < in->n_seats; i++)
        printf("seat %u %s %s %s\n", (unsigned)in->session_id, proto_role_name(in->seat[i].role),
               in->seat[i].crane[0] ? in->seat[i].crane : "-", in->seat[i].code);
    fflush(stdout);
}

/* Sends the instructor lines that are due, on the time since the join (a wall clock: a
 * paused session's tick stands still, and the script's resume must still come). An open
 * waits for its session's info before the next line goes, so end_session knows the id. */
static void play_instructor(bot *b)
{
    print_opened(b);
    double t = cl_client_now(b->cl) - b->joined_at;
    while (!b->open_pending && b->icmd_next < b->sc.n && b->sc.cmd[b->icmd_next].t <= t) {
        const script_cmd *c = &b->sc.cmd[b->icmd_next++];
        msg_instructor m;
        if (!proto_instructor_from_script(c, cl_client_welcome(b->cl)->session_id,
                                          b->opened_session, &m))
            continue;
        if (m.cmd == ICMD_OPEN_SESSION) {
            cl_client_session_info(b->cl, 0, &b->info_gen);
            b->open_pending = 1;
            b->open_sent_at = cl_client_now(b->cl);
        }
        int r = cl_client_send_instructor(b->cl, &m);
        if (r != 0)
            fprintf(stderr, "crane-client: %s:%d: not sent: %s\n", b->o->script_path, c->line,
                    cl_strerror(r));
    }
}

static void print_stats(const bot *b)
{
    const cl_stats *st = cl_client_stats(b->cl);
    const cl_interp *ip = cl_client_interp(b->cl);
    /* snapshot_bytes counts every snapshot received, the dropped and same-tick ones too */
    uint64_t received = st->snapshots + st->snapshots_same_tick + st->snapshots_old +
                        st->snapshots_no_baseline + st->snapshots_bad;
    fprintf(stderr,
            "crane-client: stats snapshots=%llu full=%llu old=%llu same_tick=%llu no_baseline=%llu "
            "bad=%llu "
            "bytes_avg=%.0f bytes_max=%llu events=%llu dup=%llu gap=%llu inputs=%llu acks=%llu "
            "signals=%llu rtt_ms=%u loss_pct=%.1f lost=%llu seq_span=%llu delay_ms=%.1f "
            "jitter_ms=%.1f event_lag_ms_avg=%.1f "
            "event_lag_ms_max=%.1f wire_in=%llu wire_out=%llu samples=%llu extrap=%llu\n",
            (unsigned long long)st->snapshots, (unsigned long long)st->snapshots_full,
            (unsigned long long)st->snapshots_old, (unsigned long long)st->snapshots_same_tick,
            (unsigned long long)st->snapshots_no_baseline, (unsigned long long)st->snapshots_bad,
            received ? (double)st->snapshot_bytes / (double)received : 0.0,
            (unsigned long long)st->snapshot_bytes_max, (unsigned long long)st->events,
            (unsigned long long)st->events_dup, (unsigned long long)st->events_gap,
            (unsigned long long)st->inputs_sent, (unsigned long long)st->acks_sent,
            (unsigned long long)st->signals_sent, (unsigned)st->rtt_ms, st->snapshot_loss_pct,
            (unsigned long long)st->snapshots_lost, (unsigned long long)st->snapshot_seq_span,
            1000.0 * cl_interp_delay(ip), 1000.0 * ip->jitter,
            b->n_lagged ? 1000.0 * b->event_lag_sum / (double)b->n_lagged : 0.0,
            1000.0 * b->event_lag_max, (unsigned long long)st->wire_bytes_in,
            (unsigned long long)st->wire_bytes_out, (unsigned long long)ip->samples,
            (unsigned long long)ip->extrapolated);
}

static int stop_requested(void)
{
    sigset_t pending;
    if (sigpending(&pending) != 0)
        return 0;
    return sigismember(&pending, SIGINT) == 1 || sigismember(&pending, SIGTERM) == 1;
}

static int run_loop(bot *b)
{
    const app_options *o = b->o;
    int joined = 0;
    for (;;) {
        if (stop_requested()) {
            if (!o->quiet)
                fprintf(stderr, "crane-client: stopped by a signal\n");
            return APP_EXIT_OK;
        }
        int r = cl_client_service(b->cl, 2);
        if (r < 0) {
            fprintf(stderr, "crane-client: network failure: %s\n", cl_strerror(r));
            return APP_EXIT_RUNTIME;
        }
        cl_state st = cl_client_state(b->cl);
        if (st == CL_STATE_REJECTED) {
            const msg_reject *rj = cl_client_reject(b->cl);
            fprintf(stderr, "crane-client: rejected (%s): %s\n", reject_name(rj->reason),
                    cl_client_reason(b->cl));
            if (joined)
                drain_events(b);
            return joined ? APP_EXIT_CLOSED : APP_EXIT_REJECTED;
        }
        if (st == CL_STATE_TIMED_OUT) {
            fprintf(stderr, "crane-client: timeout: %s\n", cl_client_reason(b->cl));
            return APP_EXIT_TIMEOUT;
        }
        if (st == CL_STATE_CLOSED) {
            fprintf(stderr, "crane-client: %s\n", cl_client_reason(b->cl));
            if (joined)
                drain_events(b);
            return joined ? APP_EXIT_CLOSED : APP_EXIT_TIMEOUT;
        }
        if (st != CL_STATE_JOINED)
            continue;
        if (!joined) {
            joined = 1;
            if ((r = on_joined(b)) != 0)
                return r;
        }
        if ((r = drain_events(b)) != 0)
            return r;
        int script_over = 0;
        if (b->have_script && cl_client_welcome(b->cl)->role == ROLE_INSTRUCTOR) {
            play_instructor(b);
            /* The levers and signals an instructor's script may hold are not its to send;
             * the script is over at its end line, once every command went out. */
            script_over = b->icmd_next >= b->sc.n && !b->open_pending &&
                          b->sc.n > 0 && b->sc.cmd[b->sc.n - 1].kind == SCMD_END &&
                          cl_client_now(b->cl) - b->joined_at >= b->sc.cmd[b->sc.n - 1].t;
        } else if (b->have_script) {
            script_over = play_script(b);
        }
        double now = cl_client_now(b->cl);
        if (b->csv && now >= b->next_row) {
            if (write_row(b) != 0)
                return APP_EXIT_RUNTIME;
            b->next_row += 1.0 / o->rate_hz;
            if (b->next_row < now)
                b->next_row = now + 1.0 / o->rate_hz;
        }
        if (b->complete && now - b->complete_at >= o->linger_s)
            break;
        if (o->duration_s > 0 && now - b->joined_at >= o->duration_s)
            break;
        if (script_over) {
            if (!o->quiet)
                fprintf(stderr, "crane-client: script ended\n");
            break;
        }
    }
    /* The state at the moment we stop, so every bot's file ends on a comparable row. */
    if (b->csv && write_row(b) != 0)
        return APP_EXIT_RUNTIME;
    return APP_EXIT_OK;
}

int headless_run(const app_options *o)
{
    bot b;
    memset(&b, 0, sizeof b);
    b.o = o;

    sigset_t stop;
    sigemptyset(&stop);
    sigaddset(&stop, SIGINT);
    sigaddset(&stop, SIGTERM);
    sigprocmask(SIG_BLOCK, &stop, NULL);

    if (o->script_path) {
        b.script_text = sim_read_file(o->script_path, SIM_FILE_MAX, &b.script_len);
        if (!b.script_text) {
            fprintf(stderr, "crane-client: cannot read script '%s': %s\n", o->script_path,
                    strerror(errno));
            return APP_EXIT_USAGE;
        }
    }
    int status = APP_EXIT_OK;
    if (o->events_path && !(b.events = open_output(o->events_path, "events")))
        status = APP_EXIT_USAGE;
    if (status == 0 && o->csv_path && !(b.csv = open_output(o->csv_path, "CSV")))
        status = APP_EXIT_USAGE;
    if (status == 0) {
        char err[256];
        cl_config cfg = {
            .host = o->host,
            .port = o->port,
            .code = o->code,
            .name = o->name,
            .interp_delay_s = o->delay_s,
            .time_scale = o->time_scale,
        };
        int r = cl_client_create(&cfg, &b.cl, err, sizeof err);
        if (r != 0) {
            fprintf(stderr, "crane-client: %s\n", err);
            status = r == CL_ERESOLVE || r == CL_EINVAL ? APP_EXIT_USAGE : APP_EXIT_RUNTIME;
        }
    }
    if (status == 0) {
        status = run_loop(&b);
        if (cl_client_state(b.cl) == CL_STATE_JOINED)
            cl_client_disconnect(b.cl, 200);
        if (!o->quiet)
            print_stats(&b);
    }
    if (close_output(b.events, o->events_path ? o->events_path : "", "events") != 0 ||
        close_output(b.csv, o->csv_path ? o->csv_path : "", "CSV") != 0)
        if (status == APP_EXIT_OK)
            status = APP_EXIT_RUNTIME;
    cl_client_destroy(b.cl);
    script_free(&b.sc);
    free(b.script_text);
    return status;
}
