/*
 * sv_session.c: one live session. It owns the world of one scenario, the seats and their
 * codes, the members (clients that watch it), the operators' input per crane and a ring of
 * the last SV_RING quantised states that snapshot deltas are taken against.
 *
 * A tick: step the world as many times as the tick holds physics steps (collecting the
 * events of every step, in order), run the deadmen, then push the new state into the ring
 * and send each member that is due one a snapshot against the newest state it
 * acknowledged. A member that has acknowledged a state equal (except for the tick) to the
 * current one has nothing to learn from a snapshot: it gets one only every
 * SV_IDLE_SNAPSHOT_MS as a keep-alive (docs/protocol.md 6.4). Nothing here allocates after
 * sv_session_create(); the encode buffers are on the stack. The wire's "tick" is the
 * world's step count (time = tick x dt).
 *
 * The session reaches its members' connections only through its link (sv_session_link,
 * filled in by the server that holds it): it sends, rejects and sends an admin back to the
 * lobby through that table and calls nothing in sv_server.c.
 */
#include "server_local.h"

#include <inttypes.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Sends through the link; -1 when no server holds the session (or it stopped sending). */
static int link_send(const sv_session *s, int slot, int channel, const uint8_t *buf, size_t len)
{
    if (!s->link.send)
        return -1;
    return s->link.send(s->link.ctx, slot, channel, buf, len);
}

static void link_reject(const sv_session *s, int slot, int reason, const char *text)
{
    if (s->link.reject)
        s->link.reject(s->link.ctx, slot, reason, text, 0);
}

sv_session *sv_session_create(uint32_t id, const char *path, char *err, size_t errlen)
{
    scenario *sc = calloc(1, sizeof *sc);
    if (!sc) {
        snprintf(err, errlen, "%s: out of memory", path);
        return NULL;
    }
    char *json = NULL;
    int rc = scenario_load_file(sc, path, NULL, 0, &json, err, errlen);
    free(sc);
    if (rc != 0)
        return NULL;
    /* The resolved JSON has every definition inline: the session is made from it, as a
     * replay of its recording will be. */
    sv_session *s = sv_session_create_json(id, path, json, strlen(json), NULL, err, errlen);
    free(json);
    return s;
}

sv_session *sv_session_create_json(uint32_t id, const char *path, const char *json, size_t len,
                                   world *w, char *err, size_t errlen)
{
    sv_session *s = calloc(1, sizeof *s);
    scenario *sc = calloc(1, sizeof *sc);
    char *copy = malloc(len + 1);
    if (!s || !sc || !copy) {
        snprintf(err, errlen, "%s: out of memory", path);
        free(s);
        free(sc);
        free(copy);
        return NULL;
    }
    memcpy(copy, json, len);
    copy[len] = '\0';
    s->json = copy;
    s->json_len = len;
    if (w) {
        s->w = w;
        s->borrowed_world = 1;
    } else {
        int rc = scenario_load_string(sc, copy, len, path, NULL, NULL, 0, NULL, err, errlen);
        if (rc == 0 && !(s->w = world_create(sc))) {
            snprintf(err, errlen, "%s: out of memory creating the world", path);
            rc = SIM_ENOMEM;
        }
        if (rc != 0) {
            free(sc);
            free(copy);
            free(s);
            return NULL;
        }
    }
    free(sc);
    s->id = id;
    s->active = 1;
    s->sc = world_scenario(s->w);
    snprintf(s->path, sizeof s->path, "%s", path);
    /* A live session is assessed; its rules are refused, like the rest of a bad scenario,
     * before it starts. A replay's world is the player's and is not assessed again. */
    if (!w && sv_assess_start(s, err, errlen) != 0) {
        world_destroy(s->w);
        free(s->json);
        free(s);
        return NULL;
    }
    s->anemo_step = UINT64_MAX;
    /* The loader checked the conditions against this scenario: they parse. A replay plays
     * its recording instead (borrowed world), where their effects already are. */
    if (!w && s->sc->conditions[0] &&
        script_parse(&s->cond, s->sc->conditions, strlen(s->sc->conditions), "conditions", s->sc,
                     err, errlen) != 0) {
        sv_session_destroy(s);
        return NULL;
    }
    for (int c = 0; c < s->sc->n_cranes; c++) {
        sv_input_init(&s->crane[c], &s->sc->cranes[c]);
        s->crane[c].switches = script_initial_switches(s->sc, c);
        s->seats[s->n_seats++] =
            (sv_seat){.role = ROLE_OPERATOR, .crane = c, .capacity = 1, .occupied = 0};
    }
    int signal_places = s->sc->n_vantages > 2 ? s->sc->n_vantages : 2;
    s->seats[s->n_seats++] = (sv_seat){.role = ROLE_SIGNAL, .crane = -1, .capacity = signal_places};
    s->seats[s->n_seats++] = (sv_seat){.role = ROLE_INSTRUCTOR, .crane = -1, .capacity = 1};
    s->seats[s->n_seats++] =
        (sv_seat){.role = ROLE_OBSERVER, .crane = -1, .capacity = SV_OBSERVER_PLACES};
    return s;
}

void sv_session_destroy(sv_session *s)
{
    if (!s)
        return;
    if (!s->borrowed_world)
        world_destroy(s->w);
    assess_destroy(s->exam);
    rec_player_destroy(s->player);
    rec_reader_close(s->replay_reader);
    script_free(&s->cond);
    free(s->json);
    free(s);
}

int sv_session_find_code(const sv_session *s, const char *code)
{
    for (int i = 0; i < s->n_seats; i++)
        if (s->seats[i].code[0] && sv_codes_equal(s->seats[i].code, code))
            return i;
    return -1;
}

uint32_t sv_session_tick_now(const sv_session *s)
{
    if (s->player)
        return s->wire_tick;
    return (uint32_t)world_get_state(s->w)->tick;
}

int sv_session_add_member(sv_session *s, int slot)
{
    for (int i = 0; i < s->n_members; i++)
        if (s->members[i] == slot)
            return 0;
    if (s->n_members >= SV_MAX_MEMBERS)
        return -1;
    s->members[s->n_members++] = slot;
    return 0;
}

void sv_session_remove_member(sv_session *s, int slot)
{
    for (int i = 0; i < s->n_members; i++)
        if (s->members[i] == slot) {
            memmove(&s->members[i], &s->members[i + 1],
                    (size_t)(s->n_members - i - 1) * sizeof s->members[0]);
            s->n_members--;
            return;
        }
}

/* 1 when a signal must not reach this member: the operator of a crane whose signal
 * channel dropped (FAULT_SIGNAL_DROP). */
static int signal_dropped_for(const sv_session *s, const sv_client *cl, const sv_server *srv)
{
    return cl->role == ROLE_OPERATOR && cl->seat_session >= 0 &&
           srv->sessions[cl->seat_session] == s && cl->crane >= 0 &&
           (s->crane[cl->crane].faults & SV_FAULT_SIGNAL_DROP);
}

static void emit(sv_server *srv, sv_session *s, uint32_t tick, int type, const char *a,
                 const char *b, vec3 point, double value, int drop_signals);

/* 1 when a fault event must not reach this member: a hidden fault (point.x 0, the default
 * of a detection exercise) goes to instructors only. It is still logged and recorded, and a
 * replay of the recording keeps it from the trainees the same way. */
static int fault_hidden_from(int type, vec3 point, const sv_client *cl)
{
    return type == PEV_FAULT && point.x == 0 && cl->role != ROLE_INSTRUCTOR;
}

void sv_session_emit(sv_server *srv, sv_session *s, int type, const char *a, const char *b,
                     vec3 point, double value)
{
    emit(srv, s, sv_session_tick_now(s), type, a, b, point, value, 0);
}

void sv_session_emit_at(sv_server *srv, sv_session *s, uint32_t tick, int type, const char *a,
                        const char *b, vec3 point, double value)
{
    emit(srv, s, tick, type, a, b, point, value, 0);
}

void sv_session_emit_signal(sv_server *srv, sv_session *s, const char *a, const char *b,
                            double value)
{
    emit(srv, s, sv_session_tick_now(s), PEV_SIGNAL, a, b, v3(0, 0, 0), value, 1);
}

/* Logs a stamped event and sends it to every joined member (drop_signals: not to the
 * operators whose signal channel dropped). The caller has recorded it. */
static void deliver(sv_server *srv, sv_session *s, const msg_event *ev, int drop_signals)
{
    uint8_t buf[512];
    int n = proto_encode_event(buf, sizeof buf, ev);
    fprintf(stderr,
            "session %" PRIu32 " tick %" PRIu32 " event %" PRIu32 " %s a=%s b=%s value=%g\n", s->id,
            ev->tick, ev->seq, proto_event_name(ev->type), ev->a, ev->b, ev->value);
    if (n < 0) {
        fprintf(stderr, "session %" PRIu32 ": cannot encode event: %s\n", s->id, proto_strerror(n));
        return;
    }
    for (int i = 0; i < s->n_members; i++) {
        sv_client *cl = &srv->clients[s->members[i]];
        if (cl->state != SV_CL_JOINED)
            continue;
        if (drop_signals && signal_dropped_for(s, cl, srv))
            continue;
        if (fault_hidden_from(ev->type, ev->point, cl))
            continue;
        link_send(s, s->members[i], PROTO_CH_CONTROL, buf, (size_t)n);
        cl->n_events++;
    }
}

/* The signal in force for a late joiner's CATCH_UP: the newest signal event (live or
 * replayed), forgotten on a reset as the crew's banners are. */
static void note_signal(sv_session *s, const msg_event *ev)
{
    if (ev->type == PEV_SIGNAL) {
        s->have_signal = 1;
        s->last_signal = *ev;
    } else if (ev->type == PEV_RESET) {
        s->have_signal = 0;
    }
}

void sv_session_catch_up(const sv_session *s, msg_catch_up *out)
{
    memset(out, 0, sizeof *out);
    const world_state *st = world_get_state(s->w);
    out->tick = sv_session_tick_now(s);
    int loads = 0, done = 0;
    out->n_targets = (uint8_t)s->sc->n_targets;
    for (int i = 0; i < s->sc->n_targets; i++) {
        if (st->completed[i])
            out->done |= (uint8_t)(1u << i);
        if (s->sc->targets[i].load >= 0) {
            loads++;
            done += st->completed[i] != 0;
        }
    }
    /* As the headless client counts it: a task of several lifts is complete with the last. */
    if (loads > 0 && done == loads)
        out->flags |= PROTO_CU_COMPLETE;
    int sig = s->have_signal ? sv_assess_signal_number(s->last_signal.b) : -1;
    if (sig < 0)
        return;
    out->flags |= PROTO_CU_SIGNAL;
    out->signal = (uint8_t)sig;
    out->signal_tick = s->last_signal.tick;
    /* The event's a is a client's name (PROTO_NAME_LEN at most). */
    snprintf(out->signaller, sizeof out->signaller, "%.*s", PROTO_NAME_LEN, s->last_signal.a);
    if (strstr(s->last_signal.b, " MOVE_SLOWLY"))
        out->flags |= PROTO_CU_SLOWLY;
    /* The examiner's list ends with this signal when it heard it (a live session). */
    int n = 0;
    const as_signal *as = s->exam ? assess_signals(s->exam, &n) : NULL;
    if (n > 0 && as[n - 1].tick == s->last_signal.tick && as[n - 1].signal == sig &&
        as[n - 1].answered)
        out->flags |= PROTO_CU_ANSWERED;
}

void sv_session_send_catch_up(const sv_session *s, int slot)
{
    msg_catch_up m;
    sv_session_catch_up(s, &m);
    uint8_t buf[128];
    int n = proto_encode_catch_up(buf, sizeof buf, &m);
    if (n < 0) {
        fprintf(stderr, "session %" PRIu32 ": cannot encode catch-up: %s\n", s->id,
                proto_strerror(n));
        return;
    }
    link_send(s, slot, PROTO_CH_CONTROL, buf, (size_t)n);
}

static void emit(sv_server *srv, sv_session *s, uint32_t tick, int type, const char *a,
                 const char *b, vec3 point, double value, int drop_signals)
{
    msg_event ev;
    memset(&ev, 0, sizeof ev);
    ev.tick = tick;
    ev.type = (uint8_t)type;
    snprintf(ev.a, sizeof ev.a, "%s", a ? a : "");
    snprintf(ev.b, sizeof ev.b, "%s", b ? b : "");
    ev.point = point;
    ev.value = value;
    ev.seq = ++s->event_seq;
    sv_record_event(s, &ev);
    sv_assess_event(s, &ev);
    note_signal(s, &ev);
    deliver(srv, s, &ev, drop_signals);
}

void sv_session_send_roster(sv_server *srv, sv_session *s)
{
    msg_roster r;
    memset(&r, 0, sizeof r);
    for (int i = 0; i < s->n_members && r.n < PROTO_MAX_ROSTER; i++) {
        const sv_client *cl = &srv->clients[s->members[i]];
        if (cl->state != SV_CL_JOINED)
            continue;
        r.c[r.n].client_id = cl->id;
        r.c[r.n].role = (uint8_t)cl->role;
        r.c[r.n].crane = (int8_t)cl->crane;
        snprintf(r.c[r.n].name, sizeof r.c[r.n].name, "%s", cl->name);
        uint32_t rtt = s->link.rtt_ms ? s->link.rtt_ms(s->link.ctx, s->members[i]) : 0;
        r.c[r.n].rtt_ms = (uint16_t)(rtt > 65535 ? 65535 : rtt);
        r.n++;
    }
    uint8_t buf[2048];
    int n = proto_encode_roster(buf, sizeof buf, &r);
    if (n < 0)
        return;
    for (int i = 0; i < s->n_members; i++)
        if (srv->clients[s->members[i]].state == SV_CL_JOINED)
            link_send(s, s->members[i], PROTO_CH_CONTROL, buf, (size_t)n);
}

void sv_session_invalidate_ring(sv_server *srv, sv_session *s)
{
    s->ring_n = 0;
    s->stable_tick = 0;
    for (int i = 0; i < SV_RING; i++)
        s->ring_tick[i] = 0;
    for (int i = 0; i < s->n_members; i++) {
        sv_client *cl = &srv->clients[s->members[i]];
        cl->acked_tick = 0;
        memset(cl->sent_tick, 0, sizeof cl->sent_tick);
    }
}

/* Ring slot holding `tick`, or -1. The scan reads ring_tick[], 256 bytes, not the states:
 * the ring is cold in the cache (64 states of ~840 bytes per session) and a scan of the
 * states' ticks on every acknowledgement and snapshot cost a cache miss per slot. */
static int ring_find(const sv_session *s, uint32_t tick)
{
    if (tick == 0)
        return -1;
    for (int k = 0, i = s->ring_head; k < s->ring_n; k++, i = (i + SV_RING - 1) % SV_RING)
        if (s->ring_tick[i] == tick)
            return i;
    return -1;
}

void sv_session_ack(sv_session *s, sv_client *cl, uint32_t tick)
{
    int i = ring_find(s, tick);
    if (i < 0 || cl->sent_tick[i] != tick)
        return;
    if (cl->acked_tick == 0 || (int32_t)(tick - cl->acked_tick) > 0)
        cl->acked_tick = tick;
}

/* 1 when two states are equal in everything but the tick (bytewise: states are zeroed,
 * padding included, before they are filled). */
static int same_but_tick(const proto_state *a, const proto_state *b)
{
    const size_t off = offsetof(proto_state, n_cranes);
    return memcmp((const char *)a + off, (const char *)b + off, sizeof *a - off) == 0;
}

/* Adds the current state to the ring and returns its slot. A state for a tick the ring
 * already has (paused) is not added again when it is the same; when it differs (an
 * instructor changed something while paused, or a reset sent the tick back) every
 * baseline is forgotten, since a tick must name one state only. */
static int ring_push(sv_server *srv, sv_session *s, const proto_state *st)
{
    if (s->ring_n > 0) {
        const proto_state *h = &s->ring[s->ring_head];
        if (h->tick == st->tick && memcmp(h, st, sizeof *st) == 0)
            return s->ring_head;
        if ((int32_t)(st->tick - h->tick) <= 0)
            sv_session_invalidate_ring(srv, s);
    }
    if (s->ring_n == 0 || s->stable_tick == 0 || !same_but_tick(&s->ring[s->ring_head], st))
        s->stable_tick = st->tick;
    s->ring_head = (s->ring_head + 1) % SV_RING;
    if (s->ring_n < SV_RING)
        s->ring_n++;
    s->ring_tick[s->ring_head] = st->tick;
    s->ring[s->ring_head] = *st;
    /* The slot's previous tick is gone: no member may use it as a baseline any more. */
    for (int i = 0; i < s->n_members; i++) {
        sv_client *cl = &srv->clients[s->members[i]];
        cl->sent_tick[s->ring_head] = 0;
    }
    return s->ring_head;
}

/* 1 when the client has acknowledged a state of the current run of unchanged states (so
 * it holds exactly what a snapshot now would tell it). */
static int client_up_to_date(const sv_session *s, const sv_client *cl)
{
    if (cl->acked_tick == 0 || s->stable_tick == 0 ||
        (int32_t)(cl->acked_tick - s->stable_tick) < 0)
        return 0;
    int b = ring_find(s, cl->acked_tick);
    return b >= 0 && cl->sent_tick[b] == cl->acked_tick;
}

static void send_snapshot(sv_server *srv, sv_session *s, int slot, int ring_slot, uint64_t now_ms)
{
    sv_client *cl = &srv->clients[slot];
    const proto_state *cur = &s->ring[ring_slot];
    const proto_state *base = NULL;
    int b = ring_find(s, cl->acked_tick);
    if (b >= 0 && b != ring_slot && cl->sent_tick[b] == cl->acked_tick)
        base = &s->ring[b];
    uint8_t buf[PROTO_MAX_SNAPSHOT];
    int n = proto_encode_snapshot(buf, sizeof buf, cur, base);
    /* Any failure against the baseline (too large, counts changed, not older): full. */
    if (n < 0 && base)
        n = proto_encode_snapshot(buf, sizeof buf, cur, NULL);
    if (n < 0) {
        fprintf(stderr, "session %" PRIu32 ": cannot encode snapshot: %s\n", s->id,
                proto_strerror(n));
        return;
    }
    proto_snapshot_stamp(buf, (size_t)n, (uint8_t)cl->n_snapshots);
    if (link_send(s, slot, PROTO_CH_STATE, buf, (size_t)n) == 0) {
        cl->sent_tick[ring_slot] = cur->tick;
        cl->n_snapshots++;
        cl->last_snap_ms = now_ms;
    }
}

/* The snapshot's wind is the anemometer on the jib or boom tip: the whole wind there (the
 * mean and every gust profile; the field is uniform), sampled once a second of simulated
 * time as a crane's display updates, and at once after the wind is set. Sampling keeps an
 * idle session's states equal between samples, so idle clients stay thinned
 * (docs/protocol.md 6.4) while the wind gusts. */
static void anemometer(sv_session *s, proto_state *st)
{
    const world_state *ws = world_get_state(s->w);
    uint64_t per = (uint64_t)llround(1.0 / s->sc->dt);
    if (per < 1)
        per = 1;
    if (s->anemo_step == UINT64_MAX || ws->tick / per != s->anemo_step / per) {
        vec3 u = world_wind_now(s->w);
        double v = sqrt(u.x * u.x + u.y * u.y);
        s->anemo_mps = v;
        s->anemo_dir_rad = v > 1e-9 ? atan2(u.y, u.x) : ws->wind.direction_rad;
        s->anemo_step = ws->tick;
    }
    proto_state_set_wind(st, s->anemo_mps, s->anemo_dir_rad);
}

/* Before the step from the world's current tick: the ticked frames due by then, the deadman
 * by the tick, and every crane's input (recorded when it changed). Messages, faults and
 * operator loss change inputs between ticks; ticked frames at any step. */
static void inputs_for_step(sv_server *srv, sv_session *s)
{
    const scenario *sc = s->sc;
    uint32_t tick = sv_session_tick_now(s);
    uint32_t grace = (uint32_t)llround(SV_INPUT_GRACE_MS / 1000.0 / sc->dt);
    for (int c = 0; c < sc->n_cranes; c++) {
        uint32_t before;
        int r = sv_input_due(&s->crane[c], tick, grace, &before);
        if (r & SV_DUE_DEADMAN)
            sv_session_emit(srv, s, PEV_DEADMAN, sc->cranes[c].id, "", v3(0, 0, 0),
                            SV_INPUT_GRACE_MS / 1000.0);
        if ((r & SV_DUE_APPLIED) && before != s->crane[c].switches)
            sv_input_announce(srv, s, c, before);
        sv_input_fill(&s->crane[c], &s->in.crane[c]);
    }
    sv_record_inputs(s);
}

static void step_world(sv_server *srv, sv_session *s)
{
    const scenario *sc = s->sc;
    s->step_acc += srv->tick_s;
    /* The tolerance keeps 1/60 s in steps of 1/120 s at exactly two steps per tick. */
    while (s->step_acc >= sc->dt * (1.0 - 1e-9)) {
        s->step_acc -= sc->dt;
        inputs_for_step(srv, s);
        world_step(s->w, &s->in, sc->dt);
        sv_record_after_step(s);
        s->steps++;
        int n = 0;
        const sim_event *ev = world_events(s->w, &n);
        for (int i = 0; i < n; i++) {
            msg_event me;
            memset(&me, 0, sizeof me);
            /* Sim events keep the tick at which they happened. */
            me.tick = (uint32_t)ev[i].tick;
            me.type = (uint8_t)(PEV_SIM_BASE + (int)ev[i].type);
            snprintf(me.a, sizeof me.a, "%s", ev[i].a);
            snprintf(me.b, sizeof me.b, "%s", ev[i].b);
            me.point = ev[i].point;
            me.value = ev[i].value;
            me.seq = ++s->event_seq;
            if (ev[i].type == EV_COMPLETE)
                s->completed = 1;
            sv_record_event(s, &me);
            deliver(srv, s, &me, 0);
        }
        /* After the step's own events: a deduction follows the collision it is for. */
        sv_assess_after_step(srv, s);
    }
}

/* The scenario's conditions due before this tick's steps: each goes through the same path
 * as an instructor's command (events, recording), from "scenario". A line takes effect
 * from the step boundary nearest its time, as crane-sim plays scripts. */
static void play_conditions(sv_server *srv, sv_session *s)
{
    double t = world_get_state(s->w)->t + 0.5 * s->sc->dt;
    while (s->cond_next < s->cond.n && s->cond.cmd[s->cond_next].t <= t) {
        const script_cmd *c = &s->cond.cmd[s->cond_next++];
        msg_instructor m;
        sv_client who;
        memset(&who, 0, sizeof who);
        snprintf(who.name, sizeof who.name, "scenario");
        who.role = ROLE_INSTRUCTOR;
        who.session = who.seat_session = -1;
        if (proto_instructor_from_script(c, s->id, 0, &m) &&
            sv_session_instructor(srv, s, &who, &m) != 0)
            fprintf(stderr, "session %" PRIu32 ": condition on line %d refused\n", s->id, c->line);
    }
}

void sv_session_tick(sv_server *srv, sv_session *s, uint64_t now_ms)
{
    if (!s->active)
        return;
    const scenario *sc = s->sc;
    if (s->player) {
        sv_replay_tick(srv, s, now_ms);
    } else {
        for (int c = 0; c < sc->n_cranes; c++) {
            s->crane[c].deadman_ms = srv->deadman_ms;
            s->crane[c].ahead_ticks = (uint32_t)llround((double)srv->deadman_ms / 1000.0 / sc->dt);
            if (sv_input_deadman(&s->crane[c], now_ms))
                sv_session_emit(srv, s, PEV_DEADMAN, sc->cranes[c].id, "", v3(0, 0, 0),
                                (double)srv->deadman_ms / 1000.0);
        }
        if (!s->paused) {
            play_conditions(srv, s);
            step_world(srv, s);
        }
        sv_record_tick(srv, s, now_ms);
    }
    if (s->n_members == 0)
        return;

    uint32_t flags[SIM_MAX_CRANES] = {0};
    for (int c = 0; c < sc->n_cranes && !s->player; c++) {
        if (s->crane[c].operator_slot < 0)
            flags[c] |= PROTO_CF_NO_OPERATOR;
        if (s->crane[c].halted)
            flags[c] |= PROTO_CF_HALT;
    }
    proto_state st;
    memset(&st, 0, sizeof st); /* padding too: ring_push compares states bytewise */
    proto_state_from_world(&st, sc, world_get_state(s->w), flags);
    anemometer(s, &st);
    st.tick = sv_session_tick_now(s);
    st.paused = (uint8_t)(s->paused ? 1 : 0);
    int slot = ring_push(srv, s, &st);

    for (int i = 0; i < s->n_members; i++) {
        sv_client *cl = &srv->clients[s->members[i]];
        if (cl->state != SV_CL_JOINED)
            continue;
        cl->snap_acc += cl->snap_hz;
        if (cl->snap_acc < srv->tick_hz)
            continue;
        cl->snap_acc -= srv->tick_hz;
        /* Idle (the client has the current state): a keep-alive now and then. */
        if (client_up_to_date(s, cl) && now_ms - cl->last_snap_ms < SV_IDLE_SNAPSHOT_MS)
            continue;
        send_snapshot(srv, s, s->members[i], slot, now_ms);
    }
}

static const char *fault_name(int f)
{
    switch (f) {
    case FAULT_HOIST_BRAKE:
        return "hoist_brake";
    case FAULT_SLEW_JAM:
        return "slew_jam";
    case FAULT_LMI_FAIL:
        return "lmi_fail";
    case FAULT_CLEAR:
        return "clear";
    case FAULT_LMI_DRIFT:
        return "lmi_drift";
    case FAULT_SIGNAL_DROP:
        return "signal_drop";
    case FAULT_SLEW_BRAKE:
        return "slew_brake";
    default:
        return NULL;
    }
}

/* The LMI drift is the world's (the simulated sensor reads wrong), recorded as an op so a
 * replay re-simulates the same readings; the other faults act on the inputs (sv_input.c),
 * which are recorded anyway. */
static void set_drift(sv_session *s, int crane, double pct)
{
    world_set_lmi_drift(s->w, crane, pct);
    sv_record_op(s, &(rec_op){.kind = REC_OP_LMI_DRIFT, .crane = crane, .drift_pct = pct});
}

static void apply_fault(sv_session *s, int crane, const msg_instructor *m)
{
    sv_crane_ctl *c = &s->crane[crane];
    switch (m->fault) {
    case FAULT_HOIST_BRAKE:
        c->faults |= SV_FAULT_HOIST_BRAKE;
        break;
    case FAULT_SLEW_JAM:
        c->faults |= SV_FAULT_SLEW_JAM;
        break;
    case FAULT_LMI_FAIL:
        c->faults |= SV_FAULT_LMI_FAIL;
        break;
    case FAULT_SIGNAL_DROP:
        c->faults |= SV_FAULT_SIGNAL_DROP;
        break;
    case FAULT_SLEW_BRAKE:
        c->faults |= SV_FAULT_SLEW_BRAKE;
        break;
    case FAULT_LMI_DRIFT:
        c->lmi_drift_pct = m->value;
        set_drift(s, crane, m->value);
        break;
    default: /* FAULT_CLEAR */
        c->faults = 0;
        if (c->lmi_drift_pct != 0) {
            c->lmi_drift_pct = 0;
            set_drift(s, crane, 0);
        }
        break;
    }
}

void sv_session_end(sv_server *srv, sv_session *s, const char *who)
{
    sv_assess_finish(srv, s);
    sv_session_emit(srv, s, PEV_SESSION_ENDED, who, "", v3(0, 0, 0), 0);
    s->active = 0;
    sv_record_finish(srv, s);
    /* From the last member back (each leaves the list): the admin goes back to the lobby,
     * everyone else is told the session ended and disconnected. */
    while (s->n_members > 0) {
        int slot = s->members[s->n_members - 1];
        sv_session_remove_member(s, slot);
        if (srv->clients[slot].admin) {
            if (s->link.to_lobby)
                s->link.to_lobby(s->link.ctx, slot);
            continue;
        }
        link_reject(s, slot, REJECT_SESSION_ENDED, "session ended by the instructor");
    }
}

void sv_session_info(const sv_server *srv, const sv_session *s, int with_codes,
                     msg_session_info *out)
{
    memset(out, 0, sizeof *out);
    out->session_id = s->id;
    snprintf(out->scenario, sizeof out->scenario, "%s", s->sc->name);
    out->state = !s->active  ? PROTO_SESSION_ENDED
                 : s->paused ? PROTO_SESSION_PAUSED
                 : s->completed ? PROTO_SESSION_COMPLETE
                                : PROTO_SESSION_RUNNING;
    out->replay = s->player ? 1 : 0;
    out->tick = sv_session_tick_now(s);
    for (int k = 0; k < s->n_seats && out->n_seats < PROTO_MAX_SEATS_LISTED; k++) {
        const sv_seat *seat = &s->seats[k];
        out->seat[out->n_seats].role = (uint8_t)seat->role;
        snprintf(out->seat[out->n_seats].crane, sizeof out->seat[0].crane, "%s",
                 seat->crane >= 0 ? s->sc->cranes[seat->crane].id : "");
        if (with_codes)
            snprintf(out->seat[out->n_seats].code, sizeof out->seat[0].code, "%s", seat->code);
        out->seat[out->n_seats].capacity = (uint8_t)seat->capacity;
        out->n_seats++;
    }
    for (int i = 0; i < s->n_members && out->n_holders < PROTO_MAX_HOLDERS; i++) {
        const sv_client *cl = &srv->clients[s->members[i]];
        if (cl->state != SV_CL_JOINED || cl->seat_session < 0 ||
            srv->sessions[cl->seat_session] != s || cl->seat >= out->n_seats)
            continue;
        out->holder[out->n_holders].seat = (uint8_t)cl->seat;
        snprintf(out->holder[out->n_holders].name, sizeof out->holder[0].name, "%s", cl->name);
        out->n_holders++;
    }
}

/* The fault event's point: x = 1 when announced to the crew, 0 when hidden from it. */
static vec3 fault_point(const msg_instructor *m)
{
    return v3(m->announced ? 1.0 : 0.0, 0, 0);
}

static int finite_f(float v)
{
    return isfinite(v);
}

/* Pause and resume change only the session's flow; a repeated one is a no-op. */
static int instructor_pause(sv_server *srv, sv_session *s, const sv_client *cl, int pause)
{
    if ((s->paused != 0) == (pause != 0))
        return 0;
    s->paused = pause;
    s->status_dirty = 1;
    sv_session_emit(srv, s, pause ? PEV_PAUSED : PEV_RESUMED, cl->name, "", v3(0, 0, 0), 0);
    return 0;
}

static int instructor_reset(sv_server *srv, sv_session *s, const sv_client *cl)
{
    /* The world starts over, but the tick goes on: clients order snapshots and events
     * by tick, and a tick must never name two states. */
    uint64_t tick = world_get_state(s->w)->tick;
    sv_record_op(s, &(rec_op){.kind = REC_OP_RESET});
    world_reset(s->w);
    s->scratch = *world_get_state(s->w);
    s->scratch.tick = tick;
    world_set_state(s->w, &s->scratch);
    s->step_acc = 0;
    s->anemo_step = UINT64_MAX;
    s->cond_next = 0; /* the exercise's timeline starts over with it */
    /* A drifting LMI sensor is a fault of the crane, not of the lift: it stays. */
    for (int c = 0; c < s->sc->n_cranes; c++)
        if (s->crane[c].lmi_drift_pct != 0)
            set_drift(s, c, s->crane[c].lmi_drift_pct);
    sv_session_emit(srv, s, PEV_RESET, cl->name, "", v3(0, 0, 0), 0);
    return 0;
}

/* The wind's one way into the world from an instructor: recorded as an op so a replay
 * re-simulates it, and the anemometer reads it at once. */
static void put_wind(sv_session *s, wind_def *wd)
{
    if (!(wd->air_density > 0))
        wd->air_density = 1.225;
    world_set_wind(s->w, wd);
    sv_record_op(s, &(rec_op){.kind = REC_OP_WIND, .wind = *wd});
    s->anemo_step = UINT64_MAX;
}

static int instructor_wind(sv_server *srv, sv_session *s, const sv_client *cl,
                           const msg_instructor *m)
{
    for (int i = 0; i < 4; i++)
        if (!finite_f(m->wind[i]))
            return SV_EINVAL;
    if (m->wind[0] < 0 || m->wind[0] > 100 || m->wind[2] < 0 || m->wind[2] > 100 ||
        m->wind[3] < 0 || m->wind[3] > 3600)
        return SV_EINVAL;
    wind_def wd = world_get_state(s->w)->wind;
    wd.speed_mps = m->wind[0];
    wd.direction_rad = m->wind[1];
    wd.gust_amp_mps = m->wind[2];
    wd.gust_period_s = m->wind[3];
    put_wind(s, &wd);
    sv_session_emit(srv, s, PEV_WIND_SET, cl->name, "", v3(wd.direction_rad, 0, 0), wd.speed_mps);
    return 0;
}

static int instructor_gust(sv_server *srv, sv_session *s, const sv_client *cl,
                           const msg_instructor *m)
{
    /* The decoder checked the ranges (protocol.h, proto_gust_kind). */
    wind_def wd = world_get_state(s->w)->wind;
    if (m->gust_kind == PROTO_GUST_TURBULENCE) {
        wd.turb_sigma_mps = m->gust[0];
        wd.turb_length_m = m->gust[1] > 0 ? m->gust[1] : WIND_TURB_L_DEFAULT;
        wd.turb_seed = (uint32_t)m->arg;
    } else if (m->gust_kind == PROTO_GUST_DISCRETE) {
        wd.gust_start_s = world_get_state(s->w)->t;
        wd.gust_peak_mps = m->gust[0];
        wd.gust_rise_s = m->gust[1];
        wd.gust_duration_s = m->gust[2];
    } else {
        return SV_EINVAL;
    }
    put_wind(s, &wd);
    int turb = m->gust_kind == PROTO_GUST_TURBULENCE;
    sv_session_emit(srv, s, PEV_GUST, cl->name, turb ? "turbulence" : "gust",
                    turb ? v3(wd.turb_length_m, (double)wd.turb_seed, 0)
                         : v3(wd.gust_rise_s, wd.gust_duration_s, 0),
                    turb ? wd.turb_sigma_mps : wd.gust_peak_mps);
    return 0;
}

static int instructor_fault(sv_server *srv, sv_session *s, const msg_instructor *m)
{
    const scenario *sc = s->sc;
    const char *name = fault_name(m->fault);
    if (!name)
        return SV_EINVAL;
    /* value: the fault code, or the LMI sensor's error (%) for a drift. */
    double value = m->fault == FAULT_LMI_DRIFT ? m->value : m->fault;
    if (m->crane < 0 &&
        (m->fault == FAULT_CLEAR || m->fault == FAULT_SIGNAL_DROP || m->fault == FAULT_LMI_DRIFT)) {
        /* Every crane at once: clearing, or the faults that are not one drive's. */
        for (int c = 0; c < sc->n_cranes; c++)
            apply_fault(s, c, m);
        sv_session_emit(srv, s, PEV_FAULT, "", name, fault_point(m), value);
        return 0;
    }
    if (m->crane < 0 || m->crane >= sc->n_cranes)
        return SV_EINVAL;
    apply_fault(s, m->crane, m);
    sv_session_emit(srv, s, PEV_FAULT, sc->cranes[m->crane].id, name, fault_point(m), value);
    return 0;
}

int sv_session_instructor(sv_server *srv, sv_session *s, sv_client *cl, const msg_instructor *m)
{
    /* A replay session has no world of its own to change: only its flow is the session's. */
    if (s->player && m->cmd != ICMD_PAUSE && m->cmd != ICMD_RESUME && m->cmd != ICMD_END)
        return sv_replay_instructor(srv, s, cl, m);
    switch (m->cmd) {
    case ICMD_PAUSE:
        return instructor_pause(srv, s, cl, 1);
    case ICMD_RESUME:
        return instructor_pause(srv, s, cl, 0);
    case ICMD_RESET:
        return instructor_reset(srv, s, cl);
    case ICMD_SET_WIND:
        return instructor_wind(srv, s, cl, m);
    case ICMD_SET_GUST:
        return instructor_gust(srv, s, cl, m);
    case ICMD_FAULT:
        return instructor_fault(srv, s, m);
    case ICMD_END:
        sv_session_end(srv, s, cl->name);
        return 0;
    default:
        return SV_EINVAL;
    }
}

/* ------------------------------------------------------------------------------------------
 * Seat takeover: the code of a one-place seat presented again from a new connection takes
 * the seat at once (an operator whose client died need not wait for the server to notice).
 */
int sv_session_take_over(sv_server *srv, sv_session *s, int seat, int slot)
{
    sv_seat *st = &s->seats[seat];
    if (st->capacity != 1)
        return -1;
    int si = -1;
    for (int i = 0; i < srv->n_sessions; i++)
        if (srv->sessions[i] == s)
            si = i;
    for (int i = 0; i < srv->max_clients; i++) {
        sv_client *old = &srv->clients[i];
        if (i == slot || old->state != SV_CL_JOINED || old->seat_session != si ||
            old->seat != seat)
            continue;
        fprintf(stderr, "%s: client %" PRIu32 " '%s' loses its seat to a new connection\n",
                old->addr, old->id, old->name);
        /* No operator_lost or role_left: the seat is not empty for a moment, and the new
         * holder's join announces the change (seat_taken_over, then role_joined). */
        link_reject(s, i, REJECT_TAKEN_OVER, "your seat was taken over by a new connection");
        return 0;
    }
    return -1;
}
