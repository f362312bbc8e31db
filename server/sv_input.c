/*
 * sv_input.c: what an operator's input does to a crane. Only frames newer than the last
 * one applied count (sequence numbers compare modulo 2^32); a message carries the newest
 * frame and up to three earlier ones, so one lost datagram loses nothing, and a repeated or
 * reordered one changes nothing. The deadman takes the levers to neutral when the operator
 * goes quiet; an operator who leaves halts the crane until someone re-takes the seat.
 * Instructor faults act here, between the operator's levers and the world. Times are
 * passed in (ms); nothing reads a clock.
 *
 * Ticked frames (docs/protocol.md 4.4) carry the world tick they are meant for: they wait in
 * a ring until the step from that tick (sv_input_due()), so a client the machine did not run
 * for a moment, which had sent its levers ahead, moves its crane on time; and a client that
 * has sent nothing for the tick the world is at gets its levers released after a short grace
 * (SV_INPUT_GRACE_MS) rather than held, the deadman of a station that stalled.
 *
 * Switches: the halt and the LMI key-switch are the operator's hands and go with them (to
 * neutral on a deadman or when the operator leaves), and so is the horn; the selectors (heave
 * compensation, configuration, hoist gear) stay where they were set, as the knobs in a cab do, so
 * an operator who drops out does not turn the heave compensation off. Every change of an operator's
 * switches is an event to every client (PEV_SWITCHED, sv_input_announce()); the horn's is PEV_HORN,
 * which every client plays, as everyone on a site hears a crane's horn.
 */
#include "server_local.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define SW_HANDS (SIM_SW_HALT | SIM_SW_LMI_BYPASS | SIM_SW_HORN)
#define SW_SELECTORS (SIM_SW_HEAVE_MASK | SIM_SW_CONFIG_ALT | SIM_SW_HOIST_FAST)

void sv_input_init(sv_crane_ctl *c, const crane_def *cd)
{
    memset(c, 0, sizeof *c);
    c->n_axes = cd->n_axes;
    c->hoist_axis = -1;
    c->slew_axis = -1;
    c->operator_slot = -1;
    c->deadman_ms = SV_DEADMAN_MS;
    c->ahead_ticks = 30;
    c->slew_last = 1.0;
    for (int a = 0; a < cd->n_axes; a++) {
        if (cd->axes[a].kind == AXIS_HOIST && c->hoist_axis < 0)
            c->hoist_axis = a;
        if (cd->axes[a].kind == AXIS_REVOLUTE && c->slew_axis < 0)
            c->slew_axis = a;
    }
}

void sv_input_operator_joined(sv_crane_ctl *c, int slot, uint64_t now_ms)
{
    c->operator_slot = slot;
    c->ever_operated = 1;
    c->halted = 0;
    c->have_seq = 0;
    c->armed = 0;
    c->deadman = 0;
    c->last_input_ms = now_ms;
    memset(c->lever, 0, sizeof c->lever);
    c->switches &= SW_SELECTORS;
    c->ticked = c->have_tick = 0;
    c->q_head = c->q_n = 0;
    c->n_due = c->n_late = 0;
    c->late_max = 0;
}

void sv_input_operator_left(sv_crane_ctl *c)
{
    c->operator_slot = -1;
    c->halted = 1;
    c->armed = 0;
    c->deadman = 0;
    memset(c->lever, 0, sizeof c->lever);
    c->switches &= SW_SELECTORS;
    c->ticked = c->have_tick = 0;
    c->q_head = c->q_n = 0;
}

/* seq a is newer than b, modulo 2^32. */
static int seq_newer(uint32_t a, uint32_t b)
{
    return (int32_t)(a - b) > 0;
}

/* tick a is later than b, modulo 2^32 (the wire's ticks are the world's low 32 bits). */
static int tick_after(uint32_t a, uint32_t b)
{
    return (int32_t)(a - b) > 0;
}

static void take_levers(sv_crane_ctl *c, const int16_t *lever, uint32_t switches)
{
    for (int a = 0; a < c->n_axes; a++)
        c->lever[a] = (double)lever[a] / 32767.0;
    if (c->slew_axis >= 0 && fabs(c->lever[c->slew_axis]) > SV_SLEW_RELEASED)
        c->slew_last = c->lever[c->slew_axis] > 0 ? 1.0 : -1.0;
    /* The decoder refuses unknown bits; the mask keeps a caller that skipped it safe. */
    if (sim_switches_valid(switches))
        c->switches = switches & SIM_SW_KNOWN;
}

/* A ticked frame into the queue; returns 0, or 1 (invalid: meant for a tick before the
 * previous frame's), 2 (the queue is full) or 3 (too far ahead: a client's estimate of the
 * server's clock ran ahead, no fault of the protocol's). */
static int queue_frame(sv_crane_ctl *c, const proto_input_frame *f, uint32_t now_tick)
{
    if (c->have_tick && tick_after(c->last_tick, f->tick))
        return 1;
    if (tick_after(f->tick, now_tick + c->ahead_ticks))
        return 3;
    if (c->q_n >= SV_INPUT_QUEUE)
        return 2;
    sv_input_frame *q = &c->queue[(c->q_head + c->q_n) % SV_INPUT_QUEUE];
    q->tick = f->tick;
    q->switches = f->switches;
    memcpy(q->lever, f->lever, sizeof q->lever);
    c->q_n++;
    c->have_tick = 1;
    c->last_tick = f->tick;
    return 0;
}

int sv_input_apply(sv_crane_ctl *c, const msg_input *m, uint64_t now_ms, uint32_t now_tick,
                   sv_input_result *res)
{
    memset(res, 0, sizeof *res);
    if (m->n_axes != c->n_axes || m->n_frames < 1 || m->n_frames > PROTO_INPUT_REDUNDANCY)
        return SV_EINVAL;
    /* Frames oldest first, so the newest valid one is applied last and sets the levers. */
    int order[PROTO_INPUT_REDUNDANCY];
    int n = m->n_frames;
    for (int i = 0; i < n; i++)
        order[i] = i;
    for (int i = 1; i < n; i++)
        for (int j = i; j > 0 && seq_newer(m->frames[order[j - 1]].seq, m->frames[order[j]].seq);
             j--) {
            int t = order[j];
            order[j] = order[j - 1];
            order[j - 1] = t;
        }
    const proto_input_frame *newest = NULL;
    for (int k = 0; k < n; k++) {
        const proto_input_frame *f = &m->frames[order[k]];
        if (c->have_seq && !seq_newer(f->seq, c->last_seq)) {
            res->stale++;
            continue;
        }
        int bad = 0;
        for (int a = 0; a < c->n_axes; a++)
            if (f->lever[a] == INT16_MIN)
                bad = 1;
        if (bad) {
            res->invalid++;
            continue;
        }
        if (m->ticked) {
            int q = queue_frame(c, f, now_tick);
            if (q == 1) {
                res->invalid++;
                continue;
            }
            if (q == 2 || q == 3) {
                /* The sequence stays where it was, so a resend of it and the newer ones can
                 * still be taken once the queue has room, or the world has come nearer. */
                res->dropped += n - k;
                break;
            }
        }
        c->have_seq = 1;
        c->last_seq = f->seq;
        res->applied++;
        newest = f;
    }
    res->switches_before = c->switches;
    if (newest) {
        if (!m->ticked) {
            take_levers(c, newest->lever, newest->switches);
            /* Levers for now replace any meant for later. */
            c->ticked = 0;
            c->q_head = c->q_n = 0;
            c->deadman = 0;
        }
        c->last_input_ms = now_ms;
        c->armed = 1;
    }
    return 0;
}

int sv_input_due(sv_crane_ctl *c, uint32_t tick, uint32_t grace_ticks, uint32_t *switches_before)
{
    int r = 0;
    *switches_before = c->switches;
    const sv_input_frame *f = NULL;
    while (c->q_n > 0 && !tick_after(c->queue[c->q_head].tick, tick)) {
        f = &c->queue[c->q_head];
        c->n_due++;
        if (f->tick != tick) {
            c->n_late++;
            if (tick - f->tick > c->late_max)
                c->late_max = tick - f->tick;
        }
        c->q_head = (c->q_head + 1) % SV_INPUT_QUEUE;
        c->q_n--;
    }
    /* f stays valid: taking frames out of the ring writes nothing into it. */
    if (f && c->operator_slot >= 0) {
        take_levers(c, f->lever, f->switches);
        c->ticked = 1;
        c->cur_tick = f->tick;
        c->deadman = 0;
        r |= SV_DUE_APPLIED;
    }
    if (c->ticked && !c->deadman && c->operator_slot >= 0 &&
        tick_after(tick, c->cur_tick + grace_ticks)) {
        c->deadman = 1;
        memset(c->lever, 0, sizeof c->lever);
        r |= SV_DUE_DEADMAN;
    }
    return r;
}

int sv_input_deadman(sv_crane_ctl *c, uint64_t now_ms)
{
    if (c->operator_slot < 0 || !c->armed || c->deadman || c->ticked)
        return 0;
    if (now_ms - c->last_input_ms < c->deadman_ms)
        return 0;
    c->deadman = 1;
    memset(c->lever, 0, sizeof c->lever);
    return 1;
}

void sv_input_fill(const sv_crane_ctl *c, crane_input *out)
{
    memset(out, 0, sizeof *out);
    if (!c->deadman && c->operator_slot >= 0) {
        for (int a = 0; a < c->n_axes; a++)
            out->lever[a] = c->lever[a];
        out->switches = c->switches;
    } else {
        out->switches = c->switches & SW_SELECTORS;
    }
    if (c->halted)
        out->switches |= SIM_SW_HALT;
    if ((c->faults & SV_FAULT_SLEW_JAM) && c->slew_axis >= 0)
        out->lever[c->slew_axis] = 0.0;
    /* A slew brake that fails to hold: a released lever lets the slew creep on the way it
     * last turned, as wind and the load's swing would carry a free slew ring. */
    if ((c->faults & SV_FAULT_SLEW_BRAKE) && !(c->faults & SV_FAULT_SLEW_JAM) &&
        c->slew_axis >= 0 && fabs(out->lever[c->slew_axis]) <= SV_SLEW_RELEASED)
        out->lever[c->slew_axis] = c->slew_last * SV_FAULT_SLEW_CREEP;
    if ((c->faults & SV_FAULT_HOIST_BRAKE) && c->hoist_axis >= 0) {
        double v = out->lever[c->hoist_axis] + SV_FAULT_CREEP;
        out->lever[c->hoist_axis] = v > 1.0 ? 1.0 : v;
    }
    if (c->faults & SV_FAULT_LMI_FAIL)
        out->switches |= SIM_SW_LMI_BYPASS;
}

int sv_input_switch_text(uint32_t before, uint32_t after, int k, char *out, size_t cap)
{
    static const char *const heave[] = {"off", "crane", "winch", "?"};
    int n = 0;
    uint32_t d = before ^ after;
    const char *text[5] = {0};
    char buf[5][24];
    if (d & SIM_SW_HALT)
        text[n++] = after & SIM_SW_HALT ? "halt=on" : "halt=off";
    if (d & SIM_SW_LMI_BYPASS)
        text[n++] = after & SIM_SW_LMI_BYPASS ? "lmi_bypass=on" : "lmi_bypass=off";
    if (d & SIM_SW_HEAVE_MASK) {
        snprintf(buf[n], sizeof buf[n], "heave=%s",
                 heave[(after & SIM_SW_HEAVE_MASK) >> SIM_SW_HEAVE_SHIFT]);
        text[n] = buf[n];
        n++;
    }
    if (d & SIM_SW_CONFIG_ALT)
        text[n++] = after & SIM_SW_CONFIG_ALT ? "config=alt" : "config=base";
    if (d & SIM_SW_HOIST_FAST)
        text[n++] = after & SIM_SW_HOIST_FAST ? "hoist_fast=on" : "hoist_fast=off";
    if (k < 0 || k >= n)
        return 0;
    snprintf(out, cap, "%s", text[k]);
    return 1;
}

void sv_input_announce(sv_server *srv, sv_session *s, int crane, uint32_t before)
{
    char b[32];
    uint32_t after = s->crane[crane].switches;
    if ((before ^ after) & SIM_SW_HORN)
        sv_session_emit(srv, s, PEV_HORN, s->sc->cranes[crane].id,
                        after & SIM_SW_HORN ? "on" : "off", v3(0, 0, 0), (double)after);
    for (int k = 0; sv_input_switch_text(before, after, k, b, sizeof b); k++)
        sv_session_emit(srv, s, PEV_SWITCHED, s->sc->cranes[crane].id, b, v3(0, 0, 0),
                        (double)after);
}
