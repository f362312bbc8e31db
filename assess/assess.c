/*
 * assess.c: the examiner's scoring of one session (assess.h). It watches the world after
 * every step: the events of the step (collisions, LMI warnings and cut-outs, completion),
 * each load's landings (the hoist rope's angle from the vertical when the supports take the
 * load again), the axes' rates after a hand signal (a STOP is answered when the crane is at
 * rest, a motion signal when the matching axis moves the signalled way) and the course
 * rules. A deduction is made at the step where an examiner would see the fault: a
 * collision's first touch, a STOP's limit running out with the crane still moving.
 *
 * Everything is a function of the scenario, the rules and what is fed in, so the server's
 * live assessment and the debrief's re-run from a recording agree deduction for deduction.
 */
#include "assess.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* A load counts as lifted after this long without support, and as landed when the
 * supports carry at least this share of its weight (completion uses the same half). */
#define AIRBORNE_S 0.5
#define LANDED_SHARE 0.5
/* A pair that touches again this soon after it separated is still the same contact (a box
 * bouncing on an edge): no new collision deduction. */
#define REBOUND_S 1.0
#define MAX_ENDS 16

/* The axis that answers a motion signal, per crane: index and the sign of its rate. */
typedef struct {
    int axis[SIM_MAX_CRANES];
    int dir[SIM_MAX_CRANES]; /* +1, -1, or 0 = either way (TRAVEL) */
} motion_map;

struct assess {
    const scenario *sc;
    as_rules r;
    int n_ded;
    as_deduction ded[AS_MAX_DEDUCTIONS];
    int n_sig;
    as_signal sig[AS_MAX_SIGNALS];
    int pending; /* index of the signal being timed, or -1 */
    int dropped;
    int started;
    uint64_t start_tick, tick;
    uint64_t completed_tick;
    int finished;
    int at_rest; /* at the last step */
    motion_map motion[SIG__COUNT];
    /* landings, per body */
    int airborne[SIM_MAX_BODIES];
    int off_steps[SIM_MAX_BODIES];
    /* course rules */
    int fired[AS_MAX_COURSE];
    /* the last separations (collision_end), for rebounds: a ring */
    struct {
        char a[AS_TEXT_LEN], b[AS_TEXT_LEN];
        uint64_t tick;
    } ends[MAX_ENDS];
    int n_ends, next_end;
    int was_inside[AS_MAX_COURSE], was_on[AS_MAX_COURSE];
};

const char *assess_kind_name(int kind)
{
    static const char *const names[] = {
#define AS_KIND_NAME(name, text) text,
        AS_KINDS(AS_KIND_NAME)
#undef AS_KIND_NAME
    };
    if (kind < 0 || kind >= AS_KIND__COUNT)
        return NULL;
    return names[kind];
}

void assess_rules_default(as_rules *r)
{
    memset(r, 0, sizeof *r);
    r->max_points = 100;
    r->pass_points = 70;
    r->reference_s = 0; /* a scenario that names no reference time is not timed */
    r->time_points_per_s = 0.5;
    r->time_max_points = 20;
    r->incomplete_points = 20;
    r->n_bands = 3;
    r->bands[0] = (as_band){.max_speed_mps = 0.3, .points = 5};
    r->bands[1] = (as_band){.max_speed_mps = 1.0, .points = 10};
    r->bands[2] = (as_band){.max_speed_mps = INFINITY, .points = 25};
    r->lmi_warning_points = 3;
    r->lmi_cutout_points = 10;
    r->sway_limit_rad = 2.0 * SIM_DEG;
    r->sway_points = 5;
    r->stop_limit_s = 2.0;
    r->estop_limit_s = 1.0;
    r->stop_points = 10;
    r->rest_fraction = 0.02;
    r->motion_limit_s = 3.0;
    r->motion_window_s = 10.0;
    r->motion_points = 3;
    r->motion_fraction = 0.05;
}

/* Which axis of crane c answers signal sig, and which way. Hoist: rope shorter is up. The
 * slewing axis (the radius axis): SWING_LEFT is counter-clockwise seen from above, which is
 * the operator's left looking along the jib. A luffing boom: LOWER_BOOM is the direction
 * that increases the load moment (its moment_sign); a trolley and a telescope: OUT and
 * EXTEND are. */
static void motion_axis(const crane_def *cd, int sig, int *axis, int *dir)
{
    *axis = -1;
    *dir = 0;
    for (int i = 0; i < cd->n_axes && *axis < 0; i++) {
        const axis_def *ax = &cd->axes[i];
        int ms = ax->moment_sign ? ax->moment_sign : 1;
        int is_slew = i == cd->radius_axis;
        switch (sig) {
        case SIG_HOIST:
        case SIG_LOWER:
            if (ax->kind == AXIS_HOIST) {
                *axis = i;
                *dir = sig == SIG_HOIST ? -1 : 1;
            }
            break;
        case SIG_SWING_LEFT:
        case SIG_SWING_RIGHT:
            if (is_slew) {
                *axis = i;
                *dir = sig == SIG_SWING_LEFT ? 1 : -1;
            }
            break;
        case SIG_RAISE_BOOM:
        case SIG_LOWER_BOOM:
            if (ax->kind == AXIS_REVOLUTE && !is_slew && ax->moment_sign != 0) {
                *axis = i;
                *dir = sig == SIG_LOWER_BOOM ? ms : -ms;
            }
            break;
        case SIG_TROLLEY_IN:
        case SIG_TROLLEY_OUT:
            if (ax->kind == AXIS_PRISMATIC && strstr(ax->id, "trolley")) {
                *axis = i;
                *dir = sig == SIG_TROLLEY_OUT ? ms : -ms;
            }
            break;
        case SIG_EXTEND_BOOM:
        case SIG_RETRACT_BOOM:
            if (ax->kind == AXIS_PRISMATIC && strstr(ax->id, "tele")) {
                *axis = i;
                *dir = sig == SIG_EXTEND_BOOM ? ms : -ms;
            }
            break;
        case SIG_TRAVEL:
            if (ax->kind == AXIS_PRISMATIC && strstr(ax->id, "travel")) {
                *axis = i;
                *dir = 0;
            }
            break;
        default:
            break;
        }
    }
}

static int is_stop(int sig)
{
    return sig == SIG_STOP || sig == SIG_EMERGENCY_STOP || sig == SIG_DOG_EVERYTHING;
}

assess *assess_create(const scenario *sc, const as_rules *r)
{
    assess *a = calloc(1, sizeof *a);
    if (!a)
        return NULL;
    a->sc = sc;
    a->r = *r;
    a->pending = -1;
    for (int s = 0; s < SIG__COUNT; s++)
        for (int c = 0; c < SIM_MAX_CRANES; c++) {
            a->motion[s].axis[c] = -1;
            if (c < sc->n_cranes)
                motion_axis(&sc->cranes[c], s, &a->motion[s].axis[c], &a->motion[s].dir[c]);
        }
    return a;
}

void assess_destroy(assess *a)
{
    free(a);
}

static void deduct(assess *a, uint64_t tick, assess_kind kind, double points, double value,
                   vec3 point, const char *fmt, ...) __attribute__((format(printf, 7, 8)));

static void deduct(assess *a, uint64_t tick, assess_kind kind, double points, double value,
                   vec3 point, const char *fmt, ...)
{
    if (!(points > 0))
        return; /* a rule worth nothing is not a deduction */
    if (a->n_ded >= AS_MAX_DEDUCTIONS) {
        a->dropped++;
        return;
    }
    as_deduction *d = &a->ded[a->n_ded++];
    memset(d, 0, sizeof *d);
    d->tick = tick;
    d->kind = kind;
    d->points = points;
    d->value = value;
    d->point = point;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(d->text, sizeof d->text, fmt, ap);
    va_end(ap);
}

static int timed_signal(int sig, const assess *a)
{
    if (is_stop(sig))
        return 1;
    for (int c = 0; c < a->sc->n_cranes; c++)
        if (a->motion[sig].axis[c] >= 0)
            return 1;
    return 0;
}

void assess_signal(assess *a, uint64_t tick, int signal)
{
    if (a->finished || signal < 0 || signal >= SIG__COUNT)
        return;
    /* MOVE_SLOWLY and the hoist choices modify or prepare; they leave the timing alone. */
    if (!timed_signal(signal, a)) {
        if (a->n_sig < AS_MAX_SIGNALS)
            a->sig[a->n_sig++] = (as_signal){.tick = tick, .signal = signal};
        else
            a->dropped++;
        return;
    }
    if (a->n_sig >= AS_MAX_SIGNALS) {
        a->dropped++;
        return;
    }
    as_signal *s = &a->sig[a->n_sig];
    *s = (as_signal){.tick = tick, .signal = signal, .timed = 1};
    /* A new signal ends the timing of the one before (the signalman moved on). */
    if (a->pending >= 0)
        a->sig[a->pending].end_tick = tick;
    a->pending = a->n_sig++;
    if (is_stop(signal) && a->started && a->at_rest) {
        s->answered = 1;
        s->response_tick = s->end_tick = tick;
        a->pending = -1;
    }
}

/* Every axis of every crane slower than rest_fraction of its top speed. */
static int crane_at_rest(const assess *a, const world_state *st)
{
    for (int c = 0; c < a->sc->n_cranes; c++) {
        const crane_def *cd = &a->sc->cranes[c];
        for (int i = 0; i < cd->n_axes; i++)
            if (fabs(st->crane[c].qd[i]) > a->r.rest_fraction * cd->axes[i].v_max)
                return 0;
    }
    return 1;
}

static int motion_matches(const assess *a, const world_state *st, int sig)
{
    for (int c = 0; c < a->sc->n_cranes; c++) {
        int i = a->motion[sig].axis[c];
        if (i < 0)
            continue;
        double v = st->crane[c].qd[i];
        double need = a->r.motion_fraction * a->sc->cranes[c].axes[i].v_max;
        int dir = a->motion[sig].dir[c];
        if (dir == 0 ? fabs(v) > need : v * dir > need)
            return 1;
    }
    return 0;
}

/* The angle from the vertical of rope r, top to bottom. */
static double rope_angle(const world *w, int r)
{
    const scenario *sc = world_scenario(w);
    const world_state *st = world_get_state(w);
    const rope_def *rd = &sc->ropes[r];
    vec3 top = rd->top.kind == END_TIP ? world_tip_position(w, rd->top.a, rd->top.b)
                                       : st->body[rd->top.a].x;
    vec3 bot = rd->bottom.kind == END_TIP ? world_tip_position(w, rd->bottom.a, rd->bottom.b)
                                          : st->body[rd->bottom.a].x;
    vec3 d = sim_v3sub(top, bot);
    return atan2(sqrt(d.x * d.x + d.y * d.y), fabs(d.z));
}

double assess_sway_angle(const world *w, int crane)
{
    const scenario *sc = world_scenario(w);
    for (int r = 0; r < sc->n_ropes; r++)
        if (sc->ropes[r].kind == ROPE_HOIST && sc->ropes[r].crane == crane)
            return rope_angle(w, r);
    return 0;
}

/* The largest angle of the hoist ropes that carry load `body` (through the hook blocks its
 * slings hang from), or of any hoist rope hung from it directly. */
static double load_sway(const world *w, int body)
{
    const scenario *sc = world_scenario(w);
    double worst = 0;
    for (int s = 0; s < sc->n_ropes; s++) {
        const rope_def *sl = &sc->ropes[s];
        if (sl->bottom.kind != END_BODY || sl->bottom.a != body)
            continue;
        if (sl->kind == ROPE_HOIST) {
            double th = rope_angle(w, s);
            worst = th > worst ? th : worst;
            continue;
        }
        if (sl->top.kind != END_BODY)
            continue;
        for (int h = 0; h < sc->n_ropes; h++) {
            const rope_def *hr = &sc->ropes[h];
            if (hr->kind == ROPE_HOIST && hr->bottom.kind == END_BODY &&
                hr->bottom.a == sl->top.a) {
                double th = rope_angle(w, h);
                worst = th > worst ? th : worst;
            }
        }
    }
    return worst;
}

static int course_ball(const assess *a, const char *name)
{
    for (int k = 0; k < a->r.n_course; k++) {
        const as_course_rule *cr = &a->r.course[k];
        if (cr->kind == AS_BALL_KNOCKED && cr->obstacle >= 0 &&
            strcmp(a->sc->obstacles[cr->obstacle].id, name) == 0)
            return k;
    }
    return -1;
}

static void on_collision_end(assess *a, const sim_event *e)
{
    int k = a->next_end;
    snprintf(a->ends[k].a, sizeof a->ends[k].a, "%s", e->a);
    snprintf(a->ends[k].b, sizeof a->ends[k].b, "%s", e->b);
    a->ends[k].tick = e->tick;
    a->next_end = (k + 1) % MAX_ENDS;
    if (a->n_ends < MAX_ENDS)
        a->n_ends++;
}

/* 1 when the pair of e separated less than REBOUND_S before it. */
static int is_rebound(const assess *a, const sim_event *e)
{
    for (int k = 0; k < a->n_ends; k++)
        if (e->tick >= a->ends[k].tick &&
            (double)(e->tick - a->ends[k].tick) * a->sc->dt < REBOUND_S &&
            ((!strcmp(a->ends[k].a, e->a) && !strcmp(a->ends[k].b, e->b)) ||
             (!strcmp(a->ends[k].a, e->b) && !strcmp(a->ends[k].b, e->a))))
            return 1;
    return 0;
}

static void on_collision(assess *a, const sim_event *e)
{
    if (is_rebound(a, e))
        return;
    int k = course_ball(a, e->a);
    if (k < 0)
        k = course_ball(a, e->b);
    if (k >= 0) {
        if (!a->fired[k]) {
            a->fired[k] = 1;
            deduct(a, e->tick, AS_BALL_KNOCKED, a->r.course[k].points, e->value, e->point,
                   "ball %.40s knocked off", a->sc->obstacles[a->r.course[k].obstacle].id);
        }
        return;
    }
    double points = 0;
    for (int b = 0; b < a->r.n_bands; b++)
        if (e->value <= a->r.bands[b].max_speed_mps) {
            points = a->r.bands[b].points;
            break;
        }
    deduct(a, e->tick, AS_COLLISION, points, e->value, e->point, "%.24s/%.24s %.2f m/s", e->a, e->b,
           e->value);
}

static void watch_landings(assess *a, const world *w, uint64_t tick)
{
    const scenario *sc = a->sc;
    const world_state *st = world_get_state(w);
    int airborne_steps = (int)ceil(AIRBORNE_S / sc->dt);
    for (int b = 0; b < sc->n_bodies; b++) {
        if (sc->bodies[b].kind != BODY_LOAD)
            continue;
        double weight = sc->bodies[b].mass_kg * sc->gravity;
        if (st->body[b].support_n <= 0) {
            if (++a->off_steps[b] >= airborne_steps)
                a->airborne[b] = 1;
            continue;
        }
        a->off_steps[b] = 0;
        if (a->airborne[b] && st->body[b].support_n >= LANDED_SHARE * weight) {
            a->airborne[b] = 0;
            double th = load_sway(w, b);
            if (th > a->r.sway_limit_rad)
                deduct(a, tick, AS_LANDING_SWAY, a->r.sway_points, th, st->body[b].x,
                       "%.32s landed swinging %.1f deg", sc->bodies[b].id, th / SIM_DEG);
        }
    }
}

static void watch_signal(assess *a, const world_state *st, uint64_t tick)
{
    if (a->pending < 0)
        return;
    as_signal *s = &a->sig[a->pending];
    double since = (double)(tick - s->tick) * a->sc->dt;
    const char *name = sim_signal_name(s->signal);
    if (is_stop(s->signal)) {
        if (crane_at_rest(a, st)) {
            s->answered = 1;
            s->response_tick = s->end_tick = tick;
            a->pending = -1;
            return;
        }
        double limit = s->signal == SIG_EMERGENCY_STOP ? a->r.estop_limit_s : a->r.stop_limit_s;
        if (!s->late && since >= limit * (1 - 1e-9)) {
            s->late = 1;
            deduct(a, tick, AS_STOP_RESPONSE, a->r.stop_points, since, v3(0, 0, 0),
                   "%s at %.1f s: not at rest in %.1f s", name, (double)s->tick * a->sc->dt, limit);
        }
        return;
    }
    if (motion_matches(a, st, s->signal)) {
        s->answered = 1;
        s->response_tick = s->end_tick = tick;
        a->pending = -1;
        return;
    }
    if (!s->late && since >= a->r.motion_limit_s * (1 - 1e-9)) {
        s->late = 1;
        deduct(a, tick, AS_MOTION_RESPONSE, a->r.motion_points, since, v3(0, 0, 0),
               "%s at %.1f s: no motion in %.1f s", name, (double)s->tick * a->sc->dt,
               a->r.motion_limit_s);
    }
    if (since >= a->r.motion_window_s) {
        s->end_tick = tick;
        a->pending = -1;
    }
}

static void watch_course(assess *a, const world_state *st, uint64_t tick)
{
    const scenario *sc = a->sc;
    for (int k = 0; k < a->r.n_course; k++) {
        const as_course_rule *cr = &a->r.course[k];
        if (cr->kind != AS_CHAIN_OFF_GROUND || cr->body < 0)
            continue;
        const body_def *bd = &sc->bodies[cr->body];
        vec3 x = st->body[cr->body].x;
        double bottom = x.z - (bd->kind == BODY_HOOK ? bd->half.x : bd->half.z);
        int inside = x.x >= cr->region_min[0] && x.x <= cr->region_max[0] &&
                     x.y >= cr->region_min[1] && x.y <= cr->region_max[1];
        int on = bottom - sc->ground_z <= cr->chain_length_m;
        if (inside && !on && (!a->was_inside[k] || a->was_on[k]))
            deduct(a, tick, AS_CHAIN_OFF_GROUND, cr->points, bottom - sc->ground_z, x,
                   "%.32s: chain off the ground", cr->id);
        a->was_inside[k] = inside;
        a->was_on[k] = on;
    }
}

int assess_step(assess *a, const world *w)
{
    if (a->finished)
        return 0;
    const world_state *st = world_get_state(w);
    int before = a->n_ded;
    uint64_t tick = st->tick;
    if (!a->started) {
        a->started = 1;
        a->start_tick = tick > 0 ? tick - 1 : 0;
    }
    a->tick = tick;
    int n = 0;
    const sim_event *ev = world_events(w, &n);
    for (int i = 0; i < n; i++) {
        const sim_event *e = &ev[i];
        switch (e->type) {
        case EV_COLLISION:
            on_collision(a, e);
            break;
        case EV_COLLISION_END:
            on_collision_end(a, e);
            break;
        case EV_OVERLOAD_WARNING:
            deduct(a, e->tick, AS_LMI_WARNING, a->r.lmi_warning_points, e->value, e->point,
                   "LMI warning %.24s at %.0f %%", e->a, e->value);
            break;
        case EV_OVERLOAD_CUTOUT:
            deduct(a, e->tick, AS_LMI_CUTOUT, a->r.lmi_cutout_points, e->value, e->point,
                   "LMI cut-out %.24s at %.0f %%", e->a, e->value);
            break;
        case EV_COMPLETE:
            if (!a->completed_tick)
                a->completed_tick = e->tick;
            break;
        default:
            break;
        }
    }
    watch_landings(a, w, tick);
    watch_signal(a, st, tick);
    watch_course(a, st, tick);
    a->at_rest = crane_at_rest(a, st);
    return a->n_ded - before;
}

int assess_finish(assess *a, const world *w)
{
    if (a->finished)
        return 0;
    int before = a->n_ded;
    const world_state *st = world_get_state(w);
    const scenario *sc = a->sc;
    uint64_t tick = st->tick;
    if (!a->started)
        a->start_tick = tick;
    /* A STOP still unanswered at the end was never obeyed. */
    if (a->pending >= 0) {
        as_signal *s = &a->sig[a->pending];
        if (is_stop(s->signal) && !s->late) {
            s->late = 1;
            deduct(a, tick, AS_STOP_RESPONSE, a->r.stop_points, (double)(tick - s->tick) * sc->dt,
                   v3(0, 0, 0), "%s at %.1f s: never at rest", sim_signal_name(s->signal),
                   (double)s->tick * sc->dt);
        }
        s->end_tick = tick;
        a->pending = -1;
    }
    uint64_t end = a->completed_tick ? a->completed_tick : tick;
    double took = (double)(end - a->start_tick) * sc->dt;
    if (a->r.reference_s > 0 && took > a->r.reference_s) {
        double p = (took - a->r.reference_s) * a->r.time_points_per_s;
        if (p > a->r.time_max_points)
            p = a->r.time_max_points;
        deduct(a, end, AS_TIME, p, took, v3(0, 0, 0), "%.1f s against %.1f s", took,
               a->r.reference_s);
    }
    if (sc->n_targets > 0 && !a->completed_tick)
        deduct(a, tick, AS_INCOMPLETE, a->r.incomplete_points, took, v3(0, 0, 0),
               "the lift was not completed");
    a->finished = 1;
    return a->n_ded - before;
}

const as_deduction *assess_deductions(const assess *a, int *n)
{
    *n = a->n_ded;
    return a->ded;
}

const as_signal *assess_signals(const assess *a, int *n)
{
    *n = a->n_sig;
    return a->sig;
}

double assess_score(const assess *a)
{
    double s = a->r.max_points;
    for (int i = 0; i < a->n_ded; i++)
        s -= a->ded[i].points;
    return s > 0 ? s : 0;
}

int assess_passed(const assess *a)
{
    return assess_score(a) >= a->r.pass_points;
}

uint64_t assess_completed_tick(const assess *a)
{
    return a->completed_tick;
}

int assess_dropped(const assess *a)
{
    return a->dropped;
}

const as_rules *assess_rules(const assess *a)
{
    return &a->r;
}
