/*
 * cl_client.c: the client's session logic on top of cl_net.c: the join handshake, the
 * snapshot path (baseline look-up in the ring, decode, drop what is older than the newest,
 * interpolation buffer, acknowledgement), the operator's input frames, the event queue and
 * the timeouts.
 *
 * Same tick: while a session is paused its tick stands still, and the server sends the
 * same tick again, as a keep-alive every 250 ms and at once when the state changed in
 * place (the pause flag itself, a wind set while paused). Such a snapshot keeps the
 * connection alive, replaces the newest state when it differs (ring, latest, view and the
 * interpolation buffer's newest view), and is acknowledged like any other: until the
 * server has our acknowledgement of the changed state it resends it at the full rate.
 *
 * Acknowledgements: operators acknowledge in every INPUT. Viewers send an ACK for a
 * snapshot only when one is due (ack_due(): a full snapshot, ACK_PERIOD_S since the last
 * ACK, or a baseline older than ACK_STALE_S), about 6 a second at 30 Hz instead of one per
 * snapshot; the server's deltas then reference a slightly older baseline.
 *
 * Lifetime, in order: create (allocates the scenario and the client, starts the ENet
 * connect) -> service, service, ... (no allocation) -> destroy. The state moves
 * CONNECTING -> JOINED, or to one of the end states REJECTED, TIMED_OUT, CLOSED; an end
 * state is final.
 */
#define _POSIX_C_SOURCE 200809L /* clock_gettime */

#include "cl_local.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

struct cl_client {
    cl_config cfg;
    char host[256];
    char code[PROTO_CODE_LEN + 1];
    char name[PROTO_NAME_LEN + 1];
    cl_net *net;
    cl_state state;
    char reason[256];
    int have_reject;
    msg_reject reject;
    msg_roster roster;         /* the last MSG_ROSTER */
    msg_session_list sessions; /* the last MSG_SESSION_LIST */
    uint32_t sessions_gen;
    /* Replay sessions: the newest MSG_REPLAY_STATUS (have_replay 0 in a live session) and
     * the timeline's marks; the catalog from MSG_RECORDING_LIST. */
    int have_replay;
    msg_replay_status replay;
    uint32_t replay_gen;
    msg_replay_marks marks;
    int have_deductions; /* the replay's MSG_REPLAY_DEDUCTIONS came */
    msg_replay_deductions deductions;
    msg_recording_list recordings;
    uint32_t recordings_gen;
    uint32_t roster_gen; /* rosters received */
    /* The admin's: the library, and the newest info of each session (by session id). */
    msg_scenario_list scenarios;
    uint32_t scenarios_gen;
    msg_session_info infos[PROTO_MAX_SESSIONS_LISTED];
    int n_infos, newest_info;
    uint32_t infos_gen;
    /* The CATCH_UP that followed the newest welcome (have_catch_up 0 before it). */
    int have_catch_up;
    msg_catch_up catch_up;
    int joined;
    int net_up; /* ENet has connected at least once */
    cl_welcome welcome;
    scenario *scn;
    double t_create, last_connect;
    /* The awake clock (awake_at()): its reading, and the local time of its last look. The
     * snapshot timeout counts on it, from the last snapshot's reading. */
    double awake, awake_look, last_snapshot_at;
    uint64_t heard;  /* cl_net_heard() when it last changed */
    double heard_at; /* when it did: the join's timeout counts from there */

    cl_ring ring;
    cl_interp interp;
    cl_eventq events;
    int have_latest;
    proto_state latest;
    int prev_unchanged; /* the newest state equalled the one before it */
    int have_acked;     /* a viewer's ACK went out since the join */
    double last_ack_at; /* when */
    msg_snapshot snap;  /* decode scratch, too big for the stack of a small thread */
    proto_view view;    /* scratch */
    double server_now_last;

    int input_set;
    crane_input input;
    uint32_t input_seq;
    proto_input_frame hist[PROTO_INPUT_REDUNDANCY]; /* newest first */
    int n_hist;
    double input_period, next_input;
    /* Ticked input (cl_client_queue_input()): the frames queued and not yet sent, oldest
     * first, and the tick of the newest queued. hist then holds ticked frames. */
    int ticked;
    proto_input_frame plan[CL_INPUT_PLAN];
    int plan_head, plan_n;
    uint32_t plan_tick;
    double last_input_at;

    /* snapshot loss from the gaps in the server's sequence byte: the last CL_LOSS_WINDOW
     * gaps (1: none lost), their sum, and the newest sequence byte */
    int have_seq;
    uint8_t last_seq;
    uint8_t seq_gap[CL_LOSS_WINDOW];
    int seq_n, seq_i;
    unsigned seq_sum;

    uint8_t out[PROTO_MAX_CLIENT_MSG];
    cl_stats stats;
};

const char *cl_strerror(int err)
{
    switch (err) {
#define CL_ERR_CASE(name, val, text)                                                               \
    case name:                                                                                     \
        return text;
        CL_ERRORS(CL_ERR_CASE)
#undef CL_ERR_CASE
    }
    return "unknown error";
}

const char *cl_state_name(cl_state s)
{
    switch (s) {
    case CL_STATE_CONNECTING:
        return "connecting";
    case CL_STATE_JOINED:
        return "joined";
    case CL_STATE_REJECTED:
        return "rejected";
    case CL_STATE_TIMED_OUT:
        return "timed out";
    case CL_STATE_CLOSED:
        return "closed";
    }
    return "unknown";
}

static double mono_clock(void *user)
{
    (void)user;
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

double cl_client_now(const cl_client *cl)
{
    double t = cl->cfg.clock(cl->cfg.clock_user);
    return cl->cfg.time_scale == 1.0 ? t : t * cl->cfg.time_scale;
}

/* One gap between two looks at the clock counts this much at most on the awake clock
 * (wall seconds). The service loop looks at least every CL_LOOK_S while it runs. */
#define CL_AWAKE_STEP_S 0.25
#define CL_LOOK_S 0.125

/* The awake clock at local time now: the local clock, except that a gap between two looks
 * longer than CL_AWAKE_STEP_S counts as that. A longer gap is this client's own stall (its
 * machine did not run it, or its caller did not service it), during which it could hear
 * nothing; the server's silence is counted on this clock, as the server counts a client's
 * (server/sv_net.c), so a stall here is not blamed on the server. */
static double awake_at(cl_client *cl, double now)
{
    double step = CL_AWAKE_STEP_S * cl->cfg.time_scale;
    if (now > cl->awake_look) {
        double d = now - cl->awake_look;
        cl->awake += d < step ? d : step;
        cl->awake_look = now;
    }
    return cl->awake;
}

static void set_end(cl_client *cl, cl_state s, const char *reason)
{
    if (cl->state != CL_STATE_CONNECTING && cl->state != CL_STATE_JOINED)
        return; /* the first end state stays */
    cl->state = s;
    snprintf(cl->reason, sizeof cl->reason, "%s", reason);
}

int cl_client_create(const cl_config *cfg, cl_client **out, char *err, size_t errlen)
{
    char dummy[8];
    if (!err) {
        err = dummy;
        errlen = sizeof dummy;
    }
    if (errlen)
        err[0] = '\0';
    *out = NULL;
    if (!cfg || !cfg->host || (!cfg->code && !cfg->manual_hello)) {
        snprintf(err, errlen, "a host and a join code are required");
        return CL_EINVAL;
    }
    if (cfg->code && strlen(cfg->code) > PROTO_CODE_LEN) {
        snprintf(err, errlen, "join code longer than %d characters", PROTO_CODE_LEN);
        return CL_EINVAL;
    }
    cl_client *cl = calloc(1, sizeof *cl);
    scenario *scn = malloc(sizeof *scn);
    if (!cl || !scn) {
        free(cl);
        free(scn);
        snprintf(err, errlen, "out of memory");
        return CL_ENOMEM;
    }
    cl->scn = scn;
    cl->cfg = *cfg;
    if (!cl->cfg.clock)
        cl->cfg.clock = mono_clock;
    if (!(cl->cfg.welcome_timeout_s > 0))
        cl->cfg.welcome_timeout_s = 5.0;
    if (!(cl->cfg.snapshot_timeout_s > 0))
        cl->cfg.snapshot_timeout_s = 5.0;
    if (!(cl->cfg.time_scale > 0) || !isfinite(cl->cfg.time_scale))
        cl->cfg.time_scale = 1.0;
    if (cl->cfg.port == 0)
        cl->cfg.port = PROTO_DEFAULT_PORT;
    snprintf(cl->host, sizeof cl->host, "%s", cfg->host);
    snprintf(cl->code, sizeof cl->code, "%s", cfg->code ? cfg->code : "");
    snprintf(cl->name, sizeof cl->name, "%s", cfg->name ? cfg->name : "headless");
    cl->cfg.host = cl->host;
    cl->cfg.code = cl->code;
    cl->cfg.name = cl->name;
    cl_ring_clear(&cl->ring);
    cl_interp_init(&cl->interp, cfg->interp_delay_s,
                   cfg->extrapolate_s < 0    ? 0.0
                   : cfg->extrapolate_s == 0 ? 0.25
                                             : cfg->extrapolate_s);
    cl_eventq_init(&cl->events);
    cl->welcome.crane = -1;

    int r = cl_net_open(&cl->net, cl->host, cl->cfg.port, err, errlen);
    if (r < 0) {
        free(cl->scn);
        free(cl);
        return r;
    }
    cl->state = CL_STATE_CONNECTING;
    cl->t_create = cl->last_connect = cl->awake_look = cl_client_now(cl);
    *out = cl;
    return 0;
}

void cl_client_destroy(cl_client *cl)
{
    if (!cl)
        return;
    cl_net_close(cl->net);
    free(cl->scn);
    free(cl);
}

static int send_msg(cl_client *cl, int channel, int len, int reliable)
{
    if (len < 0)
        return CL_EPROTO;
    int r = cl_net_send(cl->net, channel, cl->out, (size_t)len, reliable);
    if (r == 0)
        cl->stats.packets_out++;
    return r;
}

static void send_hello(cl_client *cl)
{
    msg_hello h;
    memset(&h, 0, sizeof h);
    h.version = PROTO_VERSION;
    snprintf(h.code, sizeof h.code, "%s", cl->code);
    snprintf(h.name, sizeof h.name, "%s", cl->name);
    send_msg(cl, PROTO_CH_CONTROL, proto_encode_hello(cl->out, sizeof cl->out, &h), 1);
}

static void on_welcome(cl_client *cl, const uint8_t *data, size_t len, double now)
{
    msg_welcome w;
    /* A second welcome while joined moves us to another session (an instructor's
     * ICMD_JOIN): its scenario, ticks and baselines replace the old ones. */
    int rejoin = cl->state == CL_STATE_JOINED;
    if ((cl->state != CL_STATE_CONNECTING && !rejoin) || proto_decode_welcome(data, len, &w) != 0 ||
        (rejoin && w.session_id == cl->welcome.session_id)) {
        cl->stats.messages_bad++;
        return;
    }
    if (rejoin) {
        cl_ring_clear(&cl->ring);
        cl_interp_clear(&cl->interp);
        cl_eventq_init(&cl->events);
        cl->have_latest = 0;
        cl->have_replay = 0; /* the new session says so itself if it is a replay */
        cl->marks.n = 0;
        cl->have_deductions = 0;
        memset(&cl->roster, 0, sizeof cl->roster);
    }
    cl->have_catch_up = 0; /* the new session's follows its welcome */
    char err[512];
    if (w.session_id == PROTO_LOBBY_SESSION && w.scenario_len == 0) {
        /* The admin's lobby: no scenario, no world, no snapshots. */
        memset(cl->scn, 0, sizeof *cl->scn);
        snprintf(cl->scn->name, sizeof cl->scn->name, "lobby");
        cl->scn->dt = 1.0 / 120.0;
    } else if (!w.scenario || scenario_load_string(cl->scn, w.scenario, w.scenario_len, "welcome", NULL,
                                            NULL, 0, NULL, err, sizeof err) != 0) {
        char msg[sizeof cl->reason];
        snprintf(msg, sizeof msg, "the server's scenario does not load: %.200s",
                 w.scenario ? err : "missing");
        set_end(cl, CL_STATE_CLOSED, msg);
        cl_net_disconnect(cl->net);
        return;
    }
    cl->welcome = (cl_welcome){
        .client_id = w.client_id,
        .role = (proto_role)w.role,
        .crane = w.crane,
        .session_id = w.session_id,
        .tick_hz = w.tick_hz,
        .snapshot_hz = w.snapshot_hz,
        .dt = w.dt > 0 && isfinite(w.dt) ? w.dt : cl->scn->dt,
        .tick = w.tick,
        .arrival = now,
    };
    if (cl->welcome.role != ROLE_OPERATOR || w.crane < 0 || w.crane >= cl->scn->n_cranes)
        cl->welcome.crane = cl->welcome.role == ROLE_OPERATOR ? -1 : w.crane;
    cl->joined = 1;
    cl->state = CL_STATE_JOINED;
    cl->last_snapshot_at = awake_at(cl, now);
    /* The welcome's tick is no clock sample: it is reliable, so on a lossy link it may
     * arrive a retransmission or several later than it was stamped, and as the first sample
     * it set the clock offset and the jitter (so the interpolation delay) from that. The
     * first snapshot (unreliable, never resent) starts the clock instead. */
    double hz = cl->cfg.input_hz > 0 ? cl->cfg.input_hz : w.tick_hz > 0 ? w.tick_hz : 60.0;
    cl->input_period = 1.0 / hz;
    cl->next_input = now;
    /* The first input goes out before the caller sets one: the operator's knobs start where
     * the scenario does (docs/protocol.md 4.4), so it changes no switch. */
    memset(&cl->input, 0, sizeof cl->input);
    cl->ticked = 0; /* a new seat starts without ticks: nothing queued is meant for it */
    cl->plan_n = 0;
    cl->n_hist = 0;
    if (cl->welcome.role == ROLE_OPERATOR && cl->welcome.crane >= 0)
        cl->input.switches = script_initial_switches(cl->scn, cl->welcome.crane);
}

static void on_reject(cl_client *cl, const uint8_t *data, size_t len)
{
    msg_reject r;
    if (proto_decode_reject(data, len, &r) != 0) {
        cl->stats.messages_bad++;
        memset(&r, 0, sizeof r);
        r.reason = REJECT_MALFORMED;
        snprintf(r.text, sizeof r.text, "rejected (unreadable reason)");
    }
    cl->have_reject = 1;
    cl->reject = r;
    char msg[sizeof cl->reason];
    snprintf(msg, sizeof msg, "%s", r.text[0] ? r.text : "rejected by the server");
    set_end(cl, CL_STATE_REJECTED, msg);
}

/* 1 when two decoded states say the same thing (the tick aside). Field by field: decoded
 * states need not have zeroed padding. */
static int state_equal_but_tick(const proto_state *a, const proto_state *b)
{
    if (a->n_cranes != b->n_cranes || a->n_bodies != b->n_bodies || a->n_ropes != b->n_ropes ||
        a->paused != b->paused || a->wind_dmps != b->wind_dmps ||
        a->wind_dir_cdeg != b->wind_dir_cdeg)
        return 0;
    for (int c = 0; c < a->n_cranes && c < SIM_MAX_CRANES; c++) {
        const proto_crane *x = &a->crane[c], *y = &b->crane[c];
        if (a->n_axes[c] != b->n_axes[c] || x->capacity_dpct != y->capacity_dpct ||
            x->flags != y->flags)
            return 0;
        for (int k = 0; k < a->n_axes[c] && k < SIM_MAX_AXES; k++)
            if (x->q[k] != y->q[k] || x->qd[k] != y->qd[k])
                return 0;
    }
    for (int i = 0; i < a->n_bodies && i < SIM_MAX_BODIES; i++) {
        const proto_body *x = &a->body[i], *y = &b->body[i];
        if (x->q_big != y->q_big)
            return 0;
        for (int k = 0; k < 3; k++)
            if (x->x[k] != y->x[k] || x->v[k] != y->v[k] || x->q3[k] != y->q3[k] ||
                x->w[k] != y->w[k])
                return 0;
    }
    for (int r = 0; r < a->n_ropes && r < SIM_MAX_ROPES; r++)
        if (a->rope[r].tension != b->rope[r].tension || a->rope[r].length0 != b->rope[r].length0)
            return 0;
    return 1;
}

/* 1 when two decoded states are the same in everything, the tick included. */
static int state_equal(const proto_state *a, const proto_state *b)
{
    return a->tick == b->tick && a->step_hz == b->step_hz && state_equal_but_tick(a, b);
}

/* Viewers' acknowledgements (operators acknowledge in every INPUT). The server encodes
 * against the newest acknowledged state in its ring of 64 ticks (about 1 s at 60 Hz), so
 * ACK_PERIOD_S plus the round trip must stay well inside that. */
#define ACK_PERIOD_S 0.15 /* at most about one ACK per this interval ... */
#define ACK_STALE_S 0.5   /* ... but at once when the server's baseline is older than this */
/* ... and at least this often, snapshots or not: the server drops a peer it has heard
 * nothing from for 3 s (SV_SILENT_MS), and an idle session's thinned snapshots and ENet's
 * once-a-second ping left a viewer behind 20 % loss silent that long now and then. Twenty
 * datagrams in 3 s are all lost with odds of 0.2^20 = 1e-14 at 20 % loss and 0.4^20 = 1e-8
 * at 40 % (docs/server.md, "What a link survives"); ten, at 0.3 s, left 1e-4 at 40 %. */
#define ACK_KEEPALIVE_S 0.15

static void send_ack(cl_client *cl, uint32_t tick, double now)
{
    msg_ack a = {.ack_tick = tick};
    if (send_msg(cl, PROTO_CH_STATE, proto_encode_ack(cl->out, sizeof cl->out, &a), 0) == 0) {
        cl->stats.acks_sent++;
        cl->have_acked = 1;
        cl->last_ack_at = now;
    }
}

/* 1 when a viewer should acknowledge the snapshot of `tick` just decoded against
 * `base_tick` (0: full). A full snapshot means the server has no usable baseline for us; a
 * baseline older than ACK_STALE_S means our recent ACKs were lost; after a pause in
 * arrivals (loss, or sparse snapshots of a still scene) the period has run out anyway. */
static int ack_due(const cl_client *cl, uint32_t tick, uint32_t base_tick, double now)
{
    if (base_tick == 0 || !cl->have_acked || now - cl->last_ack_at >= ACK_PERIOD_S)
        return 1;
    return (double)(uint32_t)(tick - base_tick) * cl->welcome.dt > ACK_STALE_S;
}

/* Counts the snapshots lost before this one from the gap in the sequence byte. ENet's
 * sequenced channel delivers each packet once and never an older one, so a gap of g means
 * g - 1 were lost; g = 0 (a duplicate) and g >= 128 (an older one, or a wrap too far to
 * tell) are not counted. Returns 1 when the snapshot is the newest sent so far (0: a
 * duplicate or an older one). */
static int count_seq(cl_client *cl, uint8_t seq)
{
    if (!cl->have_seq) {
        cl->have_seq = 1;
        cl->last_seq = seq;
        return 1;
    }
    uint8_t g = (uint8_t)(seq - cl->last_seq);
    if (g == 0 || g >= 128)
        return 0;
    cl->last_seq = seq;
    cl->stats.snapshots_lost += (uint64_t)(g - 1);
    cl->stats.snapshot_seq_span += g;
    if (cl->seq_n == CL_LOSS_WINDOW)
        cl->seq_sum -= cl->seq_gap[cl->seq_i];
    else
        cl->seq_n++;
    cl->seq_gap[cl->seq_i] = g;
    cl->seq_sum += g;
    cl->seq_i = (cl->seq_i + 1) % CL_LOSS_WINDOW;
    cl->stats.snapshot_loss_pct =
        100.0 * (double)(cl->seq_sum - (unsigned)cl->seq_n) / (double)cl->seq_sum;
    return 1;
}

/* A decoded snapshot (in cl->snap) of the newest tick: a keep-alive, and when its state
 * differs, the newest state changed in place; unless it was sent before the one we have
 * (seq_newer 0: reordered on the way), which would undo the change. It is no clock sample
 * and no interval: the server's time has not moved. */
static void on_same_tick(cl_client *cl, uint32_t base_tick, int seq_newer, double now)
{
    cl->stats.snapshots_same_tick++;
    cl->last_snapshot_at = awake_at(cl, now);
    if (seq_newer && !state_equal(&cl->latest, &cl->snap.state)) {
        cl_ring_put(&cl->ring, &cl->snap.state); /* replaces the state of this tick */
        cl->latest = cl->snap.state;
        proto_state_to_view(&cl->snap.state, cl->scn, &cl->view);
        cl->view.tick = cl->snap.tick;
        cl_interp_replace(&cl->interp, &cl->view, (double)cl->snap.tick * cl->welcome.dt);
        cl->prev_unchanged = 0;
    }
    if (cl->welcome.role != ROLE_OPERATOR && ack_due(cl, cl->snap.tick, base_tick, now))
        send_ack(cl, cl->snap.tick, now);
}

static void on_snapshot(cl_client *cl, const uint8_t *data, size_t len, double now)
{
    if (!cl->joined) {
        cl->stats.messages_bad++;
        return;
    }
    cl->stats.snapshot_bytes += len;
    if (len > cl->stats.snapshot_bytes_max)
        cl->stats.snapshot_bytes_max = len;
    uint32_t base_tick = 0;
    uint8_t seq = 0;
    if (proto_snapshot_peek(data, len, &seq, &base_tick) != 0) {
        cl->stats.snapshots_bad++;
        return;
    }
    int seq_newer = count_seq(cl, seq);
    const proto_state *base = NULL;
    if (base_tick != 0) {
        base = cl_ring_find(&cl->ring, base_tick);
        if (!base) {
            cl->stats.snapshots_no_baseline++;
            /* Tell the server again what we do have. */
            if (cl->welcome.role != ROLE_OPERATOR && cl->have_latest &&
                now - cl->last_ack_at >= ACK_PERIOD_S)
                send_ack(cl, cl->latest.tick, now);
            return;
        }
    }
    if (proto_decode_snapshot(data, len, base, &cl->snap) != 0) {
        cl->stats.snapshots_bad++;
        return;
    }
    /* Unreliable packets arrive late, twice or not at all: only a newer state counts, or
     * the newest tick again (paused). */
    if (cl->have_latest && cl->snap.tick < cl->latest.tick) {
        cl->stats.snapshots_old++;
        return;
    }
    cl->snap.state.tick = cl->snap.tick;
    if (cl->have_latest && cl->snap.tick == cl->latest.tick) {
        on_same_tick(cl, base_tick, seq_newer, now);
        return;
    }
    if (base_tick == 0)
        cl->stats.snapshots_full++;
    cl->stats.snapshots++;
    /* Unchanged since the previous state (except the tick): a server may send these
     * sparsely when nothing moves (docs/protocol.md 6.3: no fixed snapshot rate), so their
     * spacing says nothing about the interval motion will come at; keep them (and the
     * first change after them) out of the interval estimate the interpolation delay is
     * made of. */
    int unchanged = cl->have_latest && state_equal_but_tick(&cl->latest, &cl->snap.state);
    cl_ring_put(&cl->ring, &cl->snap.state);
    cl->latest = cl->snap.state;
    cl->have_latest = 1;
    cl->stats.newest_tick = cl->snap.tick;
    cl->last_snapshot_at = awake_at(cl, now);
    proto_state_to_view(&cl->snap.state, cl->scn, &cl->view);
    cl->view.tick = cl->snap.tick;
    double interval = cl->interp.interval;
    cl_interp_push(&cl->interp, &cl->view, (double)cl->snap.tick * cl->welcome.dt, now);
    if (unchanged || cl->prev_unchanged)
        cl->interp.interval = interval;
    cl->prev_unchanged = unchanged;
    if (cl->welcome.role != ROLE_OPERATOR && ack_due(cl, cl->snap.tick, base_tick, now))
        send_ack(cl, cl->snap.tick, now);
}

static void on_event(cl_client *cl, const uint8_t *data, size_t len)
{
    msg_event e;
    if (proto_decode_event(data, len, &e) != 0) {
        cl->stats.events_bad++;
        return;
    }
    int r = cl_eventq_push(&cl->events, &e);
    if (r == 0) {
        cl->stats.events_dup++;
        return;
    }
    cl->stats.events++;
    if (r == 2)
        cl->stats.events_gap++;
    if (r == -1)
        cl->stats.events_dropped++;
}

/* Keeps the newest info per session; when full, the slot of the lowest session id (the
 * oldest session) is reused. */
static void on_session_info(cl_client *cl, const uint8_t *data, size_t len)
{
    msg_session_info m;
    if (proto_decode_session_info(data, len, &m) != 0) {
        cl->stats.messages_bad++;
        return;
    }
    int k = -1;
    for (int i = 0; i < cl->n_infos; i++)
        if (cl->infos[i].session_id == m.session_id)
            k = i;
    if (k < 0 && cl->n_infos < PROTO_MAX_SESSIONS_LISTED)
        k = cl->n_infos++;
    if (k < 0) {
        k = 0;
        for (int i = 1; i < cl->n_infos; i++)
            if (cl->infos[i].session_id < cl->infos[k].session_id)
                k = i;
    }
    cl->infos[k] = m;
    cl->newest_info = k;
    cl->infos_gen++;
}

static void on_receive(cl_client *cl, const uint8_t *data, size_t len, double now)
{
    cl->stats.packets_in++;
    int type = proto_peek_type(data, len);
    switch (type) {
    case MSG_WELCOME:
        on_welcome(cl, data, len, now);
        break;
    case MSG_REJECT:
        on_reject(cl, data, len);
        break;
    case MSG_SNAPSHOT:
        on_snapshot(cl, data, len, now);
        break;
    case MSG_EVENT:
        on_event(cl, data, len);
        break;
    case MSG_ROSTER:
        if (proto_decode_roster(data, len, &cl->roster) == 0)
            cl->roster_gen++;
        else
            cl->stats.messages_bad++;
        break;
    case MSG_SESSION_LIST:
        if (proto_decode_session_list(data, len, &cl->sessions) == 0)
            cl->sessions_gen++;
        else
            cl->stats.messages_bad++;
        break;
    case MSG_REPLAY_STATUS:
        if (proto_decode_replay_status(data, len, &cl->replay) == 0) {
            cl->have_replay = 1;
            cl->replay_gen++;
        } else {
            cl->stats.messages_bad++;
        }
        break;
    case MSG_REPLAY_MARKS:
        if (proto_decode_replay_marks(data, len, &cl->marks) != 0) {
            cl->marks.n = 0;
            cl->stats.messages_bad++;
        }
        break;
    case MSG_REPLAY_DEDUCTIONS:
        cl->have_deductions = proto_decode_replay_deductions(data, len, &cl->deductions) == 0;
        if (!cl->have_deductions)
            cl->stats.messages_bad++;
        break;
    case MSG_RECORDING_LIST:
        if (proto_decode_recording_list(data, len, &cl->recordings) == 0)
            cl->recordings_gen++;
        else
            cl->stats.messages_bad++;
        break;
    case MSG_SCENARIO_LIST:
        if (proto_decode_scenario_list(data, len, &cl->scenarios) == 0)
            cl->scenarios_gen++;
        else
            cl->stats.messages_bad++;
        break;
    case MSG_SESSION_INFO:
        on_session_info(cl, data, len);
        break;
    case MSG_CATCH_UP:
        if (cl->joined && proto_decode_catch_up(data, len, &cl->catch_up) == 0)
            cl->have_catch_up = 1;
        else
            cl->stats.messages_bad++;
        break;
    default:
        if (type < 0)
            cl->stats.messages_bad++;
        else
            cl->stats.messages_unknown++;
        break;
    }
}

static int16_t lever_q(double v)
{
    if (!(v == v))
        return 0;
    if (v > 1)
        v = 1;
    if (v < -1)
        v = -1;
    return (int16_t)lround(v * 32767.0);
}

/* Sends frame f (its seq is set here) with up to PROTO_INPUT_REDUNDANCY - 1 frames before it. */
static void send_frame(cl_client *cl, proto_input_frame f, double now)
{
    f.seq = ++cl->input_seq;
    memmove(&cl->hist[1], &cl->hist[0], sizeof cl->hist[0] * (PROTO_INPUT_REDUNDANCY - 1));
    cl->hist[0] = f;
    if (cl->n_hist < PROTO_INPUT_REDUNDANCY)
        cl->n_hist++;

    msg_input m;
    memset(&m, 0, sizeof m);
    m.ack_tick = cl->have_latest ? cl->latest.tick : 0;
    m.n_axes = (uint8_t)cl->scn->cranes[cl->welcome.crane].n_axes;
    m.n_frames = (uint8_t)cl->n_hist;
    m.ticked = (uint8_t)cl->ticked;
    memcpy(m.frames, cl->hist, sizeof m.frames);
    if (send_msg(cl, PROTO_CH_STATE, proto_encode_input(cl->out, sizeof cl->out, &m), 0) == 0)
        cl->stats.inputs_sent++;
    cl->last_input_at = now;
}

/* The operator's input when it is due. Without ticks: the current levers, one frame a period.
 * Ticked: every queued frame, each in a message of its own with the ones before it, so a
 * burst after the caller was held up keeps the redundancy of one frame a period; a period
 * with nothing queued sends an ACK now and then instead, as the acknowledgement. */
static void send_input(cl_client *cl, double now)
{
    if (!cl->ticked) {
        proto_input_frame f;
        memset(&f, 0, sizeof f);
        for (int k = 0; k < SIM_MAX_AXES; k++)
            f.lever[k] = lever_q(cl->input.lever[k]);
        f.switches = cl->input.switches;
        send_frame(cl, f, now);
        return;
    }
    if (cl->plan_n == 0) {
        if (cl->have_latest && now - cl->last_input_at >= ACK_KEEPALIVE_S * cl->cfg.time_scale &&
            now - cl->last_ack_at >= ACK_KEEPALIVE_S * cl->cfg.time_scale)
            send_ack(cl, cl->latest.tick, now);
        return;
    }
    while (cl->plan_n > 0) {
        send_frame(cl, cl->plan[cl->plan_head], now);
        cl->plan_head = (cl->plan_head + 1) % CL_INPUT_PLAN;
        cl->plan_n--;
    }
}

/* A connect attempt that has not connected after this long starts again with a new cookie
 * (docs/protocol.md §2.1). ENet resends the connect itself at least once a second (cl_net.c
 * caps its retransmit timeout), so a restart only helps when the cookie went stale or the
 * attempt's half-open peer was lost; restarting every second, as before the cookie, threw
 * away an attempt that was getting through (at 40 % loss 8 joins in 9 failed). */
#define CONNECT_RETRY_S 4.0
/* The join gives up after welcome_timeout_s without hearing anything from the server, and
 * after this many of them in all: a server that answers keeps a slow join going, as a
 * lossy link keeps a joined client. */
#define JOIN_TIMEOUTS_MAX 6

static void housekeeping(cl_client *cl, double now)
{
    const double k = cl->cfg.time_scale; /* the timeouts are wall seconds */
    if (cl->state == CL_STATE_CONNECTING && !cl_net_connected(cl->net) &&
        now - cl->last_connect >= CONNECT_RETRY_S * k) {
        cl->last_connect = now;
        cl_net_restart(cl->net);
    }
    uint64_t heard = cl_net_heard(cl->net);
    if (heard != cl->heard) {
        cl->heard = heard;
        cl->heard_at = now;
    }
    if (cl->state == CL_STATE_CONNECTING) {
        double quiet = now - (cl->heard_at > cl->t_create ? cl->heard_at : cl->t_create);
        char msg[96];
        if (quiet > cl->cfg.welcome_timeout_s * k) {
            snprintf(msg, sizeof msg, "no welcome within %.3g s (no answer from the server)",
                     cl->cfg.welcome_timeout_s);
            set_end(cl, CL_STATE_TIMED_OUT, msg);
        } else if (now - cl->t_create > JOIN_TIMEOUTS_MAX * cl->cfg.welcome_timeout_s * k) {
            snprintf(msg, sizeof msg, "no welcome within %.3g s",
                     JOIN_TIMEOUTS_MAX * cl->cfg.welcome_timeout_s);
            set_end(cl, CL_STATE_TIMED_OUT, msg);
        }
    }
    if (cl->state == CL_STATE_JOINED && cl->have_latest && cl->welcome.role != ROLE_OPERATOR &&
        now - cl->last_ack_at >= ACK_KEEPALIVE_S * k)
        send_ack(cl, cl->latest.tick, now);
    /* The lobby sends no snapshots; ENet's own timeout notices a dead server there. */
    if (cl->state == CL_STATE_JOINED && !cl_client_in_lobby(cl) &&
        awake_at(cl, now) - cl->last_snapshot_at > cl->cfg.snapshot_timeout_s * k) {
        char msg[96];
        snprintf(msg, sizeof msg, "the server stopped answering (no snapshot for %.3g s)",
                 cl->cfg.snapshot_timeout_s);
        set_end(cl, CL_STATE_TIMED_OUT, msg);
    }
    if (cl->state == CL_STATE_JOINED && cl->welcome.role == ROLE_OPERATOR &&
        cl->welcome.crane >= 0 && now >= cl->next_input) {
        send_input(cl, now);
        cl->next_input += cl->input_period;
        if (cl->next_input < now - 0.1) /* we were not called for a while: no burst */
            cl->next_input = now + cl->input_period;
    }
}

int cl_client_service(cl_client *cl, int timeout_ms)
{
    double now = cl_client_now(cl);
    const double k = cl->cfg.time_scale; /* timeout_ms and the waits are wall time */
    double deadline = now + (timeout_ms > 0 ? timeout_ms : 0) / 1000.0 * k;
    for (;;) {
        double until = deadline;
        if (cl->state == CL_STATE_JOINED && cl->welcome.role == ROLE_OPERATOR &&
            cl->next_input < until)
            until = cl->next_input;
        int wait = until > now ? (int)ceil((until - now) * 1000.0 / k) : 0;
        if (wait > (int)(CL_LOOK_S * 1000)) /* the awake clock's looks */
            wait = (int)(CL_LOOK_S * 1000);
        cl_net_event ev;
        int r = cl_net_poll(cl->net, wait, &ev);
        if (r < 0)
            return r;
        now = cl_client_now(cl);
        if (r == 1) {
            switch (ev.kind) {
            case CL_NET_CONNECTED:
                cl->net_up = 1;
                if (!cl->cfg.manual_hello)
                    send_hello(cl);
                break;
            case CL_NET_RECEIVED:
                on_receive(cl, ev.data, ev.len, now);
                break;
            case CL_NET_DISCONNECTED:
                if (cl->joined) {
                    set_end(cl, CL_STATE_CLOSED, "the server closed the connection");
                } else if (cl->net_up) {
                    set_end(cl, CL_STATE_CLOSED,
                            "the server closed the connection before the "
                            "welcome");
                } else if (cl->state == CL_STATE_CONNECTING) {
                    /* A failed or superseded connect attempt (a late answer to an earlier
                     * one ends in a disconnect too): try again until the welcome timeout. */
                    cl->last_connect = now;
                    cl_net_restart(cl->net);
                }
                break;
            case CL_NET_NONE:
                break;
            }
        }
        housekeeping(cl, now);
        if (r == 0 && now >= deadline)
            break;
    }
    cl_net_flush(cl->net);
    uint64_t bin = 0, bout = 0;
    cl_net_totals(cl->net, &bin, &bout);
    cl->stats.wire_bytes_in = bin;
    cl->stats.wire_bytes_out = bout;
    cl->stats.rtt_ms = cl_net_rtt_ms(cl->net);
    return 0;
}

void cl_client_disconnect(cl_client *cl, int timeout_ms)
{
    if (!cl_net_connected(cl->net))
        return;
    cl_net_disconnect(cl->net);
    double deadline = cl_client_now(cl) + timeout_ms / 1000.0 * cl->cfg.time_scale;
    while (cl_net_connected(cl->net) && cl_client_now(cl) < deadline) {
        cl_net_event ev;
        if (cl_net_poll(cl->net, 10, &ev) < 0)
            break;
    }
    set_end(cl, CL_STATE_CLOSED, "disconnected");
}

cl_state cl_client_state(const cl_client *cl)
{
    return cl->state;
}

int cl_client_socket(const cl_client *cl)
{
    return cl->net ? cl_net_socket(cl->net) : -1;
}

const char *cl_client_reason(const cl_client *cl)
{
    return cl->reason;
}

const msg_reject *cl_client_reject(const cl_client *cl)
{
    return cl->have_reject ? &cl->reject : NULL;
}

const msg_catch_up *cl_client_catch_up(const cl_client *cl)
{
    return cl->joined && cl->have_catch_up ? &cl->catch_up : NULL;
}

const cl_welcome *cl_client_welcome(const cl_client *cl)
{
    return cl->joined ? &cl->welcome : NULL;
}

const scenario *cl_client_scenario(const cl_client *cl)
{
    return cl->joined ? cl->scn : NULL;
}

const cl_stats *cl_client_stats(const cl_client *cl)
{
    return &cl->stats;
}

int cl_client_set_input(cl_client *cl, const crane_input *in)
{
    if (!cl->joined)
        return CL_ESTATE;
    if (cl->welcome.role != ROLE_OPERATOR || cl->welcome.crane < 0)
        return CL_EROLE;
    cl->input = *in;
    cl->input_set = 1;
    /* Levers for now: whatever was queued for later is dropped, here and (by the untimed
     * frame) at the server. */
    if (cl->ticked)
        cl->n_hist = 0;
    cl->ticked = 0;
    cl->plan_n = 0;
    return 0;
}

int cl_client_queue_input(cl_client *cl, const crane_input *in, uint32_t tick)
{
    if (!cl->joined)
        return CL_ESTATE;
    if (cl->welcome.role != ROLE_OPERATOR || cl->welcome.crane < 0)
        return CL_EROLE;
    if ((cl->ticked && (int32_t)(tick - cl->plan_tick) < 0) || cl->plan_n >= CL_INPUT_PLAN)
        return CL_EINVAL;
    if (!cl->ticked) {
        /* The redundant copies of one message are all ticked or all not. */
        cl->n_hist = 0;
        cl->ticked = 1;
    }
    proto_input_frame *f = &cl->plan[(cl->plan_head + cl->plan_n) % CL_INPUT_PLAN];
    memset(f, 0, sizeof *f);
    f->tick = tick;
    for (int k = 0; k < SIM_MAX_AXES; k++)
        f->lever[k] = lever_q(in->lever[k]);
    f->switches = in->switches;
    cl->plan_n++;
    cl->plan_tick = tick;
    cl->input = *in;
    cl->input_set = 1;
    return 0;
}

int cl_client_send_signal(cl_client *cl, int signal, int move_slowly)
{
    return cl_client_send_signal_to(cl, signal, move_slowly, -1);
}

int cl_client_send_signal_to(cl_client *cl, int signal, int move_slowly, int crane)
{
    if (!cl->joined)
        return CL_ESTATE;
    if (cl->welcome.role != ROLE_SIGNAL)
        return CL_EROLE;
    if (!sim_signal_name(signal) || crane < -1 || (cl->scn && crane >= cl->scn->n_cranes))
        return CL_EINVAL;
    msg_signal m = {.signal = (uint8_t)signal,
                    .move_slowly = move_slowly ? 1 : 0,
                    .addressed = crane >= 0,
                    .crane = (uint8_t)(crane >= 0 ? crane : 0)};
    int r = send_msg(cl, PROTO_CH_CONTROL, proto_encode_signal(cl->out, sizeof cl->out, &m), 1);
    if (r == 0)
        cl->stats.signals_sent++;
    return r;
}

int cl_client_send_instructor(cl_client *cl, const msg_instructor *m)
{
    if (!cl->joined)
        return CL_ESTATE;
    if (cl->welcome.role != ROLE_INSTRUCTOR)
        return CL_EROLE;
    return send_msg(cl, PROTO_CH_CONTROL, proto_encode_instructor(cl->out, sizeof cl->out, m), 1);
}

int cl_client_send_raw(cl_client *cl, int channel, const void *data, size_t len, int reliable)
{
    int r = cl_net_send(cl->net, channel, data, len, reliable);
    if (r == 0)
        cl->stats.packets_out++;
    return r;
}

int cl_client_next_event(cl_client *cl, msg_event *out)
{
    return cl_eventq_pop(&cl->events, out);
}

const proto_state *cl_client_latest(const cl_client *cl)
{
    return cl->have_latest ? &cl->latest : NULL;
}

double cl_client_server_time(cl_client *cl)
{
    if (!cl->joined)
        return 0.0;
    double t = cl_interp_server_now(&cl->interp, cl_client_now(cl));
    if (t < cl->server_now_last)
        t = cl->server_now_last;
    cl->server_now_last = t;
    return t;
}

int cl_client_view(cl_client *cl, proto_view *out, double *render_t)
{
    return cl_interp_sample(&cl->interp, cl_client_now(cl), out, render_t);
}

const cl_interp *cl_client_interp(const cl_client *cl)
{
    return &cl->interp;
}

const msg_roster *cl_client_roster(const cl_client *cl, uint32_t *generation)
{
    if (generation)
        *generation = cl->roster_gen;
    return &cl->roster;
}

const msg_session_list *cl_client_sessions(const cl_client *cl, uint32_t *generation)
{
    if (generation)
        *generation = cl->sessions_gen;
    return &cl->sessions;
}

const msg_replay_status *cl_client_replay_status(const cl_client *cl, uint32_t *generation)
{
    if (generation)
        *generation = cl->replay_gen;
    return cl->have_replay ? &cl->replay : NULL;
}

const msg_replay_marks *cl_client_replay_marks(const cl_client *cl)
{
    return &cl->marks;
}

const msg_replay_deductions *cl_client_replay_deductions(const cl_client *cl)
{
    return cl->have_deductions ? &cl->deductions : NULL;
}

const msg_recording_list *cl_client_recordings(const cl_client *cl, uint32_t *generation)
{
    if (generation)
        *generation = cl->recordings_gen;
    return &cl->recordings;
}

int cl_client_in_lobby(const cl_client *cl)
{
    return cl->joined && cl->welcome.session_id == PROTO_LOBBY_SESSION;
}

const msg_scenario_list *cl_client_scenarios(const cl_client *cl, uint32_t *generation)
{
    if (generation)
        *generation = cl->scenarios_gen;
    return &cl->scenarios;
}

const msg_session_info *cl_client_session_info(const cl_client *cl, uint32_t session_id,
                                               uint32_t *generation)
{
    if (generation)
        *generation = cl->infos_gen;
    if (cl->n_infos == 0)
        return NULL;
    if (session_id == 0)
        return &cl->infos[cl->newest_info];
    for (int i = 0; i < cl->n_infos; i++)
        if (cl->infos[i].session_id == session_id)
            return &cl->infos[i];
    return NULL;
}

int cl_client_request_list(cl_client *cl)
{
    uint8_t buf[16];
    int n = proto_encode_list_request(buf, sizeof buf);
    if (n < 0)
        return CL_EINVAL;
    return cl_client_send_raw(cl, PROTO_CH_CONTROL, buf, (size_t)n, 1);
}
