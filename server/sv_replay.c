/*
 * sv_replay.c: replay sessions. A replay session is a session like any other to its
 * clients (join codes, seats, roles, cameras, snapshots, events), except that its world is
 * a rec_player's: the recording's inputs drive it, not an operator's levers. Its instructor
 * plays, pauses, changes the speed (0.25x to 16x), steps one physics step, seeks to a step,
 * jumps to the next or previous recorded event, and branches a new live session from the
 * current moment.
 *
 * The wire tick of a replay is its own: it advances in real time while the replay plays
 * (one per physics step of the recording's dt, whatever the speed) and by one on every
 * seek or step, so it never goes back. Clients order snapshots and interpolate by it, and
 * a seek backwards is to them a jump like any other. Where the recording is, in recorded
 * steps, goes out in MSG_REPLAY_STATUS.
 *
 * The events the clients get are the recorded ones, sent when the replay passes their
 * step; the re-simulation's own events are not sent (they are the same when it does not
 * diverge). A stored hash that the re-simulation does not match is reported to every member
 * (replay_diverged) and in the log.
 */
#include "server_local.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define STATUS_MS 500

sv_session *sv_replay_create(uint32_t id, const char *file, int64_t recording_id, char *err,
                             size_t errlen)
{
    rec_reader *rr = NULL;
    rec_player *p = NULL;
    if (rec_reader_open(&rr, file, sv_record_build_id(), err, errlen) != 0)
        return NULL;
    const rec_info *info = rec_reader_info(rr);
    if (info->damaged)
        fprintf(stderr, "%s: damaged: %s; the intact part (up to step %" PRIu64 ") replays\n", file,
                info->damage, info->last_step);
    if (info->other_build)
        fprintf(stderr, "%s: recorded by build %s, this is %s: it may diverge\n", file,
                rec_reader_header(rr)->build_id, sv_record_build_id());
    if (rec_player_create(&p, rr, err, errlen) != 0) {
        rec_reader_close(rr);
        return NULL;
    }
    const rec_header *h = rec_reader_header(rr);
    sv_session *s = sv_session_create_json(id, file, h->scenario_json, h->scenario_len,
                                           rec_player_world(p), err, errlen);
    if (!s) {
        rec_player_destroy(p);
        rec_reader_close(rr);
        return NULL;
    }
    s->replay_reader = rr;
    s->player = p;
    s->recording_id = recording_id;
    s->replay_speed = 1.0;
    s->paused = 1; /* the instructor starts it once the crew is in */
    s->wire_tick = 1;
    s->status_dirty = 1;
    fprintf(stderr, "session %" PRIu32 ": replay of %s, steps %" PRIu64 "..%" PRIu64 "%s\n", id,
            file, info->first_step, info->last_step, info->closed ? "" : " (not closed: scanned)");
    return s;
}

static double replay_dt(const sv_session *s)
{
    return rec_reader_header(s->replay_reader)->dt;
}

/* Sends what happened at the step just reached: its recorded events, a divergence. */
static void after_advance(sv_server *srv, sv_session *s, const rec_step_result *res)
{
    for (int i = 0; i < res->n_events; i++) {
        const rec_event *e = &res->events[i];
        sv_session_emit(srv, s, e->type, e->a, e->b, e->point, e->value);
    }
    if (res->diverged) {
        uint64_t step = rec_player_step_now(s->player);
        char a[32];
        snprintf(a, sizeof a, "step %" PRIu64, step);
        fprintf(stderr,
                "session %" PRIu32 ": REPLAY DIVERGED at step %" PRIu64 ": state hash %016" PRIx64
                ", recorded %016" PRIx64 "\n",
                s->id, step, res->actual, res->expected);
        sv_session_emit(srv, s, PEV_REPLAY_DIVERGED, a, "", v3(0, 0, 0), (double)step);
    }
}

/* One recorded step; 0, or -1 at the end (then the replay pauses and says so). */
static int advance(sv_server *srv, sv_session *s)
{
    rec_step_result res;
    if (rec_player_advance(s->player, &res) != 0) {
        if (!s->paused) {
            s->paused = 1;
            s->replay_acc = 0;
            sv_session_emit(srv, s, PEV_REPLAY_END, "", "", v3(0, 0, 0),
                            (double)rec_player_step_now(s->player));
        }
        s->status_dirty = 1;
        return -1;
    }
    after_advance(srv, s, &res);
    return 0;
}

void sv_replay_tick(sv_server *srv, sv_session *s, uint64_t now_ms)
{
    double dt = replay_dt(s);
    if (!s->paused) {
        s->wire_acc += srv->tick_s;
        while (s->wire_acc >= dt * (1.0 - 1e-9)) {
            s->wire_acc -= dt;
            s->wire_tick++;
        }
        s->replay_acc += srv->tick_s * s->replay_speed;
        while (s->replay_acc >= dt * (1.0 - 1e-9)) {
            s->replay_acc -= dt;
            if (advance(srv, s) != 0)
                break;
        }
    }
    if (s->n_members > 0 && (s->status_dirty || now_ms - s->last_status_ms >= STATUS_MS)) {
        s->last_status_ms = now_ms;
        s->status_dirty = 0;
        sv_replay_send_status(srv, s, -1);
    }
}

void sv_replay_send_status(sv_server *srv, sv_session *s, int slot)
{
    const rec_info *info = rec_reader_info(s->replay_reader);
    msg_replay_status m = {
        .step = rec_player_step_now(s->player),
        .first_step = info->first_step,
        .last_step = info->last_step,
        .dt = replay_dt(s),
        .speed = (float)s->replay_speed,
        .playing = (uint8_t)(s->paused ? 0 : 1),
        .divergences = (uint32_t)rec_player_divergences(s->player),
        .recording_id = (uint32_t)s->recording_id,
    };
    uint8_t buf[128];
    int n = proto_encode_replay_status(buf, sizeof buf, &m);
    if (n < 0)
        return;
    for (int i = 0; i < s->n_members; i++) {
        int to = s->members[i];
        if ((slot < 0 || to == slot) && srv->clients[to].state == SV_CL_JOINED)
            sv_server_send(srv, to, PROTO_CH_CONTROL, buf, (size_t)n);
    }
}

/* The events a timeline marks: what an instructor jumps between in a debrief. */
static int is_mark(int type)
{
    switch (type) {
    case PEV_SIM_BASE + EV_COLLISION:
    case PEV_SIM_BASE + EV_COMPLETE:
    case PEV_SIM_BASE + EV_OVERLOAD_WARNING:
    case PEV_SIM_BASE + EV_OVERLOAD_CUTOUT:
    case PEV_SIGNAL:
    case PEV_OPERATOR_LOST:
    case PEV_RESET:
    case PEV_WIND_SET:
    case PEV_FAULT:
    case PEV_DEDUCTION:
        return 1;
    default:
        return 0;
    }
}

/* The recorded deductions with their words (MSG_REPLAY_DEDUCTIONS), so that a client lists
 * what each one was for before the replay reaches it: the marks carry steps only, and a
 * recorded event's words otherwise arrive when the replay passes its step. The live
 * examiner keeps at most AS_MAX_DEDUCTIONS, so the message has room for all of them. */
_Static_assert(PROTO_MAX_DEDUCTIONS >= AS_MAX_DEDUCTIONS, "every live deduction fits");
_Static_assert(sizeof(((rec_event *)0)->a) == PROTO_DEDUCTION_STR_MAX + 1 &&
                   sizeof(((rec_event *)0)->b) == PROTO_DEDUCTION_STR_MAX + 1,
               "a recorded event's words fit the message's strings whole");
static void send_deductions(sv_server *srv, sv_session *s, int slot)
{
    static msg_replay_deductions m; /* 34 kB: off the stack; the loop's thread only */
    static uint8_t buf[PROTO_MAX_DEDUCTIONS_MSG];
    memset(&m, 0, sizeof m);
    int n = 0;
    const rec_event *ev = rec_reader_events(s->replay_reader, &n);
    for (int i = 0; i < n && m.n < PROTO_MAX_DEDUCTIONS; i++) {
        if (ev[i].type != PEV_DEDUCTION)
            continue;
        m.d[m.n].step = ev[i].tick;
        /* a recording is a file: a value the wire cannot carry is sent as 0 points */
        float pts = (float)ev[i].value;
        m.d[m.n].points = isfinite(pts) && pts >= 0 ? pts : 0;
        snprintf(m.d[m.n].rule, sizeof m.d[m.n].rule, "%s", ev[i].a);
        snprintf(m.d[m.n].text, sizeof m.d[m.n].text, "%s", ev[i].b);
        m.n++;
    }
    int len = proto_encode_replay_deductions(buf, sizeof buf, &m);
    if (len > 0)
        sv_server_send(srv, slot, PROTO_CH_CONTROL, buf, (size_t)len);
    else
        fprintf(stderr, "session %" PRIu32 ": cannot encode the replay's deductions: %s\n", s->id,
                proto_strerror(len));
}

void sv_replay_send_marks(sv_server *srv, sv_session *s, int slot)
{
    static msg_replay_marks m; /* 5 kB: off the stack; the loop's thread only */
    static uint8_t buf[PROTO_MAX_MARKS * 12 + 16];
    memset(&m, 0, sizeof m);
    int n = 0;
    const rec_event *ev = rec_reader_events(s->replay_reader, &n);
    for (int i = 0; i < n && m.n < PROTO_MAX_MARKS; i++)
        if (is_mark(ev[i].type)) {
            m.m[m.n].step = ev[i].tick;
            m.m[m.n].type = ev[i].type;
            m.n++;
        }
    int len = proto_encode_replay_marks(buf, sizeof buf, &m);
    if (len > 0)
        sv_server_send(srv, slot, PROTO_CH_CONTROL, buf, (size_t)len);
    send_deductions(srv, s, slot);
}

/* Index of the recorded event to jump to from the current step, or -1. */
static int find_event(const sv_session *s, int forward, int type)
{
    int n = 0;
    const rec_event *ev = rec_reader_events(s->replay_reader, &n);
    uint64_t now = rec_player_step_now(s->player);
    if (forward) {
        for (int i = 0; i < n; i++)
            if (ev[i].tick > now &&
                (type == PROTO_ANY_EVENT ? is_mark(ev[i].type) : ev[i].type == type))
                return i;
    } else {
        for (int i = n - 1; i >= 0; i--)
            if (ev[i].tick < now &&
                (type == PROTO_ANY_EVENT ? is_mark(ev[i].type) : ev[i].type == type))
                return i;
    }
    return -1;
}

/* The signal in force at `step`, for a late joiner's CATCH_UP: the newest recorded signal
 * at or before it, forgotten by a reset after it, as the events played up to `step` would
 * have left it. A seek backwards must not keep a signal that comes later in the recording.
 * Its tick is the wire tick it would have had, had the replay played through from it. */
static void signal_at(sv_session *s, uint64_t step)
{
    int n = 0;
    const rec_event *ev = rec_reader_events(s->replay_reader, &n);
    const rec_event *last = NULL;
    for (int i = 0; i < n && ev[i].tick <= step; i++)
        if (ev[i].type == PEV_SIGNAL)
            last = &ev[i];
        else if (ev[i].type == PEV_RESET)
            last = NULL;
    s->have_signal = last != NULL;
    if (!last)
        return;
    msg_event *m = &s->last_signal;
    memset(m, 0, sizeof *m);
    uint64_t ago = step - last->tick;
    m->tick = ago < s->wire_tick ? s->wire_tick - (uint32_t)ago : 1;
    m->type = PEV_SIGNAL;
    m->seq = last->seq;
    snprintf(m->a, sizeof m->a, "%s", last->a);
    snprintf(m->b, sizeof m->b, "%s", last->b);
    m->point = last->point;
    m->value = last->value;
}

/* Goes to `step`: the state changes in place, and the wire tick moves on by one so that
 * every client takes the new state as the newest. */
static int seek(sv_session *s, uint64_t step)
{
    if (rec_player_seek(s->player, step) != 0)
        return SV_EINVAL;
    s->wire_tick++;
    s->replay_acc = 0;
    s->status_dirty = 1;
    signal_at(s, rec_player_step_now(s->player));
    return 0;
}

static int branch(sv_server *srv, sv_session *s, sv_client *cl)
{
    if (!s->paused)
        return SV_EINVAL;
    char err[512];
    sv_session *b = sv_session_create_json(0, s->path, s->json, s->json_len, NULL, err, sizeof err);
    if (!b) {
        fprintf(stderr, "session %" PRIu32 ": branch: %s\n", s->id, err);
        return SV_EINVAL;
    }
    /* The branch starts from this moment of the replay, tick and all, and paused: the load
     * must not swing on while the trainee connects; the instructor resumes it. */
    world_set_state(b->w, world_get_state(s->w));
    b->paused = 1;
    if (sv_server_add_session(srv, b, err, sizeof err) < 0) {
        fprintf(stderr, "session %" PRIu32 ": branch: %s\n", s->id, err);
        sv_session_destroy(b);
        return SV_EINVAL;
    }
    uint64_t step = rec_player_step_now(s->player);
    sv_record_start(srv, b, s->recording_id, s->path, step);
    const char *code = "";
    for (int k = 0; k < b->n_seats; k++)
        if (b->seats[k].role == ROLE_OPERATOR) {
            code = b->seats[k].code;
            break;
        }
    fprintf(stderr,
            "session %" PRIu32 ": client %" PRIu32 " '%s' branched session %" PRIu32
            " at step %" PRIu64 "\n",
            s->id, cl->id, cl->name, b->id, step);
    /* The codes go to the instructor who asked, not to the whole replay. */
    msg_event ev;
    memset(&ev, 0, sizeof ev);
    ev.tick = sv_session_tick_now(s);
    ev.type = PEV_BRANCH_OPENED;
    snprintf(ev.a, sizeof ev.a, "session %" PRIu32, b->id);
    snprintf(ev.b, sizeof ev.b, "%s", code);
    ev.value = (double)b->id;
    ev.seq = ++s->event_seq;
    uint8_t buf[512];
    int n = proto_encode_event(buf, sizeof buf, &ev);
    for (int i = 0; i < s->n_members && n > 0; i++)
        if (&srv->clients[s->members[i]] == cl)
            sv_server_send(srv, s->members[i], PROTO_CH_CONTROL, buf, (size_t)n);
    return 0;
}

int sv_replay_instructor(sv_server *srv, sv_session *s, sv_client *cl, const msg_instructor *m)
{
    const rec_info *info = rec_reader_info(s->replay_reader);
    switch (m->cmd) {
    case ICMD_SEEK:
        if (m->arg < info->first_step || m->arg > info->last_step)
            return SV_EINVAL;
        return seek(s, m->arg);
    case ICMD_SPEED:
        if (!(m->speed >= PROTO_SPEED_MIN && m->speed <= PROTO_SPEED_MAX))
            return SV_EINVAL;
        s->replay_speed = m->speed;
        s->status_dirty = 1;
        return 0;
    case ICMD_STEP:
        if (!s->paused)
            return SV_EINVAL;
        s->wire_tick++;
        advance(srv, s);
        s->status_dirty = 1;
        return 0;
    case ICMD_NEXT_EVENT:
    case ICMD_PREV_EVENT: {
        int i = find_event(s, m->cmd == ICMD_NEXT_EVENT, m->event_type);
        if (i < 0)
            return SV_EINVAL;
        int n = 0;
        const rec_event *ev = rec_reader_events(s->replay_reader, &n);
        uint64_t t = ev[i].tick;
        /* Stand just before it and step onto it: the clients get the event itself. */
        if (t > info->first_step) {
            if (seek(s, t - 1) != 0)
                return SV_EINVAL;
            advance(srv, s);
        } else if (seek(s, t) != 0) {
            return SV_EINVAL;
        }
        return 0;
    }
    case ICMD_BRANCH:
        return branch(srv, s, cl);
    default:
        return SV_EINVAL; /* wind, faults and resets belong to live sessions */
    }
}

int sv_replay_open_catalog(sv_server *srv, int64_t id, char *err, size_t errlen)
{
    if (!srv->catalog) {
        snprintf(err, errlen, "no catalog (recording is off)");
        return -1;
    }
    sv_rec_entry e;
    if (sv_catalog_get(srv->catalog, id, &e) != 0) {
        snprintf(err, errlen, "no recording %" PRId64 " in the catalog", id);
        return -1;
    }
    sv_session *s = sv_replay_create(0, e.file, id, err, errlen);
    if (!s)
        return -1;
    int si = sv_server_add_session(srv, s, err, errlen);
    if (si < 0)
        sv_session_destroy(s);
    return si;
}

void sv_replay_send_list(sv_server *srv, int slot)
{
    msg_recording_list l;
    memset(&l, 0, sizeof l);
    sv_rec_entry *rows = NULL;
    int n = 0;
    if (srv->catalog && sv_catalog_list(srv->catalog, &rows, &n) == 0) {
        /* The newest first: what an instructor looks for after a session. */
        for (int i = n - 1; i >= 0 && l.n < PROTO_MAX_RECORDINGS_LISTED; i--) {
            l.r[l.n].id = (uint32_t)rows[i].id;
            snprintf(l.r[l.n].scenario, sizeof l.r[l.n].scenario, "%s", rows[i].scenario);
            l.r[l.n].start_unix_s = (uint64_t)(rows[i].start_unix_ms / 1000);
            l.r[l.n].duration_s = (float)rows[i].duration_s;
            l.r[l.n].result = (uint8_t)rows[i].result;
            l.n++;
        }
    }
    free(rows);
    uint8_t buf[8192];
    int len = proto_encode_recording_list(buf, sizeof buf, &l);
    if (len > 0)
        sv_server_send(srv, slot, PROTO_CH_CONTROL, buf, (size_t)len);
}
