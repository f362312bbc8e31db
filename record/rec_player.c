/*
 * rec_player.c: re-simulates a recording from the reader's decoded arrays.
 *
 * The world is re-created from the header's scenario JSON and put at the first keyframe.
 * rec_player_advance() then does for step n what the live session did (record.h's rule):
 * the operations recorded for n in order, the inputs recorded for n, world_step() with the
 * header's dt, and for the new tick the stored hash, if any, against world_hash(). Nothing
 * is decoded or allocated while playing: four cursors walk the arrays (operations, inputs,
 * hashes, events), and a restore puts them back with a binary search.
 *
 * Seeking restores the nearest state at or before the target and simulates forward. The
 * file's keyframes are sparse (every 120 s by default, up to 39 ms of re-simulation on s0),
 * so the player also keeps marks of its own: the state and inputs every hash_steps (or a
 * multiple of it, so at most PL_MARKS of them), taken as it passes those steps, in memory
 * allocated at create. A seek takes whichever is nearest: the current step, a mark, a
 * keyframe. A recording made by a build with another world_state layout cannot use its
 * keyframes; when it starts at tick 0 it is re-simulated from the scenario's initial state
 * and the marks are its only shortcuts.
 *
 * A keyframe is untrusted bytes too: before one is restored, the integers that the
 * simulation uses as indices (charts, collision pairs) are checked against the scenario.
 */
#include "record_local.h"

#include <inttypes.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#define PL_MARKS 1024

static void set_err(char *err, size_t errlen, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void set_err(char *err, size_t errlen, const char *fmt, ...)
{
    if (!err || !errlen)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, errlen, fmt, ap);
    va_end(ap);
}

struct rec_player {
    rec_reader *r;
    world *w;
    world_inputs in;
    uint64_t step, first, last;
    double dt;
    int use_kf;
    size_t oi, ii, hi, ei; /* cursors: first op, input, hash, event not yet passed */
    int divergences;
    uint64_t checked; /* hashes of steps up to here have been compared (counted once) */
    /* Marks: slot i holds step mark_base + i * mark_every once the player has been there. */
    size_t n_marks;
    uint64_t mark_base, mark_every;
    world_state *mark_st;
    world_inputs *mark_in;
    uint8_t *mark_ok;
    world_state tmp;
};

/* Collision participants as common/collision.c codes them: kind << 24 | a << 16 | b with
 * kinds 1 ground, 2 obstacle b, 3 body b, 4 part b of crane a. The world names them by
 * indexing the scenario, so a keyframe's codes must index within it. */
static int participant_ok(const scenario *s, int code)
{
    unsigned u = (unsigned)code, kind = (u >> 24) & 0xffu, a = (u >> 16) & 0xffu, b = u & 0xffffu;
    switch (kind) {
    case 2:
        return b < (unsigned)s->n_obstacles;
    case 3:
        return b < (unsigned)s->n_bodies;
    case 4:
        return a < (unsigned)s->n_cranes && b < (unsigned)s->cranes[a].n_parts;
    default:
        return 1; /* the ground, or a kind the world names "?" without indexing */
    }
}

/* NULL when the state can be given to this scenario's world, else what is wrong. */
static const char *state_check(const scenario *s, const world_state *st)
{
    if (st->paused)
        return "a paused world (it would never step)";
    if (st->n_pairs < 0 || st->n_pairs > SIM_MAX_PAIRS)
        return "the count of collision pairs";
    for (int i = 0; i < st->n_pairs; i++)
        if (!participant_ok(s, st->pairs[i].a) || !participant_ok(s, st->pairs[i].b))
            return "a collision pair that names no part of the scenario";
    for (int c = 0; c < s->n_cranes; c++)
        if (s->cranes[c].n_charts > 0 &&
            (st->crane[c].chart < 0 || st->crane[c].chart >= s->cranes[c].n_charts))
            return "a load chart the crane does not have";
    for (int b = 0; b < s->n_bodies; b++)
        if (st->body[b].n_contacts < 0 || st->body[b].n_contacts > SIM_MAX_CONTACTS)
            return "a contact count";
    return NULL;
}

static const world_state *kf_state(const rec_reader *r, size_t i)
{
    return (const world_state *)(const void *)(r->states + i * sizeof(world_state));
}

/* First index in base[0..n) whose uint64 at byte off is >= key (after: > key). The arrays
 * ascend. */
static size_t bound(const void *base, size_t n, size_t size, size_t off, uint64_t key, int after)
{
    size_t lo = 0, hi = n;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        uint64_t v;
        memcpy(&v, (const uint8_t *)base + mid * size + off, sizeof v);
        if (v < key || (after && v == key))
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo;
}

/* The world is at `step` (before that step's operations), with inputs `in` in effect. */
static void restore(rec_player *p, const world_state *st, const world_inputs *in, uint64_t step)
{
    const rec_reader *r = p->r;
    if (st) {
        world_set_state(p->w, st);
    } else { /* the scenario's initial state (only at step 0) */
        world_reset(p->w);
    }
    p->in = *in;
    p->step = step;
    p->oi = bound(r->ops, r->n_ops, sizeof *r->ops, offsetof(rec_op_rec, step), step, 0);
    p->ii = bound(r->in, r->n_in, sizeof *r->in, offsetof(rec_in_rec, step), step, 0);
    p->hi = bound(r->hashes, r->n_hash, sizeof *r->hashes, offsetof(rec_hash_rec, step), step, 1);
    p->ei = bound(r->events, r->n_ev, sizeof *r->events, offsetof(rec_event, tick), step, 1);
}

static void apply_op(rec_player *p, const rec_op *op, uint64_t step)
{
    switch (op->kind) {
    case REC_OP_WIND:
        world_set_wind(p->w, &op->wind);
        break;
    case REC_OP_HEAVE_COMP:
        world_set_heave_comp(p->w, (heave_comp_mode)op->mode, op->lag_s);
        break;
    case REC_OP_CHART:
        world_set_chart(p->w, op->crane, op->chart);
        break;
    case REC_OP_LMI_DRIFT:
        world_set_lmi_drift(p->w, op->crane, op->drift_pct);
        break;
    case REC_OP_RESET:
        /* The session's reset keeps its tick running: the initial state at this step. */
        world_reset(p->w);
        p->tmp = *world_get_state(p->w);
        p->tmp.tick = step;
        world_set_state(p->w, &p->tmp);
        break;
    }
}

static void mark_take(rec_player *p)
{
    if (p->n_marks == 0 || p->step < p->mark_base || (p->step - p->mark_base) % p->mark_every)
        return;
    uint64_t i = (p->step - p->mark_base) / p->mark_every;
    if (i >= p->n_marks || p->mark_ok[i])
        return;
    p->mark_st[i] = *world_get_state(p->w);
    p->mark_in[i] = p->in;
    p->mark_ok[i] = 1;
}

/* One step; res may be NULL (a seek). The caller has checked step < last. */
static void step_once(rec_player *p, rec_step_result *res)
{
    const rec_reader *r = p->r;
    const uint64_t n = p->step;
    while (p->oi < r->n_ops && r->ops[p->oi].step < n)
        p->oi++;
    for (; p->oi < r->n_ops && r->ops[p->oi].step == n; p->oi++)
        apply_op(p, &r->ops[p->oi].op, n);
    while (p->ii < r->n_in && r->in[p->ii].step < n)
        p->ii++;
    for (; p->ii < r->n_in && r->in[p->ii].step == n; p->ii++) {
        const rec_in_rec *ir = &r->in[p->ii];
        crane_input *ci = &p->in.crane[ir->crane];
        const double *v = r->levers + ir->val;
        for (int a = 0; a < SIM_MAX_AXES; a++)
            if (ir->mask & (1u << a))
                ci->lever[a] = *v++;
        if (ir->sw)
            ci->switches = ir->switches;
    }
    world_step(p->w, &p->in, p->dt);
    /* A REC_OP_RESET or a paused state cannot leave the tick behind: it is the step's. */
    p->step = n + 1;
    if (world_get_state(p->w)->tick != p->step) {
        p->tmp = *world_get_state(p->w);
        p->tmp.tick = p->step;
        world_set_state(p->w, &p->tmp);
    }
    while (p->hi < r->n_hash && r->hashes[p->hi].step < p->step)
        p->hi++;
    if (res)
        memset(res, 0, sizeof *res);
    if (p->hi < r->n_hash && r->hashes[p->hi].step == p->step) {
        uint64_t want = r->hashes[p->hi].hash, got = world_hash(p->w);
        if (p->step > p->checked) {
            p->checked = p->step;
            if (want != got)
                p->divergences++;
        }
        if (res) {
            res->hash_checked = 1;
            res->diverged = want != got;
            res->expected = want;
            res->actual = got;
        }
    }
    while (p->ei < r->n_ev && r->events[p->ei].tick < p->step)
        p->ei++;
    size_t e0 = p->ei;
    while (p->ei < r->n_ev && r->events[p->ei].tick == p->step)
        p->ei++;
    if (res) {
        res->events = r->events ? r->events + e0 : NULL;
        res->n_events = (int)(p->ei - e0);
    }
    mark_take(p);
}

int rec_player_create(rec_player **out, rec_reader *r, char *err, size_t errlen)
{
    set_err(err, errlen, "%s", "");
    if (!out || !r) {
        set_err(err, errlen, "rec_player_create: %s", rec_strerror(REC_EINVAL));
        return REC_EINVAL;
    }
    *out = NULL;
    const rec_info *info = &r->info;
    if (r->n_kf == 0) {
        set_err(err, errlen, "%s: no intact keyframe, nothing to replay (%s)", r->name,
                info->damaged ? info->damage : "no chunks");
        return REC_ECORRUPT;
    }
    int same = r->h.state_size == sizeof(world_state);
    if (!same && info->first_step != 0) {
        set_err(err, errlen,
                "%s: the keyframes hold another build's world state (%" PRIu32
                " bytes, this build's %zu) and the recording starts at step %" PRIu64
                ", not 0: it cannot be re-simulated here",
                r->name, r->h.state_size, sizeof(world_state), info->first_step);
        return REC_ESTATE;
    }
    scenario *s = malloc(sizeof *s);
    rec_player *p = calloc(1, sizeof *p);
    if (!s || !p) {
        free(s);
        free(p);
        set_err(err, errlen, "%s: %s", r->name, rec_strerror(REC_ENOMEM));
        return REC_ENOMEM;
    }
    char lerr[512];
    int rc = scenario_load_string(s, r->json, r->h.scenario_len, r->name, NULL, NULL, 0, NULL, lerr,
                                  sizeof lerr);
    if (rc) {
        set_err(err, errlen, "%s", lerr[0] ? lerr : sim_strerror(rc));
        free(s);
        free(p);
        return rc == SIM_ENOMEM ? REC_ENOMEM : REC_ESCENARIO;
    }
    if (same)
        for (size_t i = 0; i < r->n_kf; i++) {
            const char *bad = state_check(s, kf_state(r, i));
            if (bad) {
                set_err(err, errlen,
                        "%s: offset %" PRIu64 ", chunk %d: the keyframe's state "
                        "does not fit the scenario: %s",
                        r->name, r->kf[i].offset, r->kf[i].chunk, bad);
                free(s);
                free(p);
                return REC_ECORRUPT;
            }
        }
    p->r = r;
    p->w = world_create(s);
    free(s);
    p->first = info->first_step;
    p->last = info->last_step;
    p->dt = r->h.dt;
    p->use_kf = same;
    /* Marks every hash_steps, or a multiple of it, so no more than PL_MARKS + 1. */
    uint64_t span = p->last - p->first, hs = r->h.hash_steps;
    uint64_t m = (span / hs + 1) / PL_MARKS + 1;
    p->mark_every = hs * m;
    uint64_t into = p->first % p->mark_every;
    if (into == 0 || p->first <= UINT64_MAX - (p->mark_every - into)) {
        p->mark_base = into ? p->first + (p->mark_every - into) : p->first;
        if (p->mark_base <= p->last)
            p->n_marks = (size_t)((p->last - p->mark_base) / p->mark_every + 1);
    }
    if (p->n_marks) {
        p->mark_st = malloc(p->n_marks * sizeof *p->mark_st);
        p->mark_in = malloc(p->n_marks * sizeof *p->mark_in);
        p->mark_ok = calloc(p->n_marks, 1);
    }
    if (!p->w || (p->n_marks && (!p->mark_st || !p->mark_in || !p->mark_ok))) {
        set_err(err, errlen, "%s: %s", r->name, rec_strerror(REC_ENOMEM));
        rec_player_destroy(p);
        return REC_ENOMEM;
    }
    restore(p, same ? kf_state(r, 0) : NULL, &r->kf[0].inputs, p->first);
    p->checked = p->first;
    *out = p;
    return 0;
}

void rec_player_destroy(rec_player *p)
{
    if (!p)
        return;
    world_destroy(p->w);
    free(p->mark_st);
    free(p->mark_in);
    free(p->mark_ok);
    free(p);
}

world *rec_player_world(rec_player *p)
{
    return p ? p->w : NULL;
}

const world_inputs *rec_player_inputs(const rec_player *p)
{
    return p ? &p->in : NULL;
}

uint64_t rec_player_step_now(const rec_player *p)
{
    return p ? p->step : 0;
}

int rec_player_divergences(const rec_player *p)
{
    return p ? p->divergences : 0;
}

int rec_player_advance(rec_player *p, rec_step_result *res)
{
    if (!p || p->step >= p->last)
        return REC_ERANGE;
    step_once(p, res);
    return 0;
}

int rec_player_seek(rec_player *p, uint64_t step)
{
    if (!p || step < p->first || step > p->last)
        return REC_ERANGE;
    const rec_reader *r = p->r;
    /* The nearest state at or before the target: where the player is, a keyframe, a mark. */
    int have = p->step <= step;
    uint64_t best = have ? p->step : 0;
    const world_state *st = NULL;
    const world_inputs *in = NULL;
    if (p->use_kf) {
        size_t k = bound(r->kf, r->n_kf, sizeof *r->kf, offsetof(rec_kf_rec, step), step, 1);
        if (k > 0 && (!have || r->kf[k - 1].step > best)) {
            have = 1;
            best = r->kf[k - 1].step;
            st = kf_state(r, k - 1);
            in = &r->kf[k - 1].inputs;
        }
    }
    if (p->n_marks && step >= p->mark_base) {
        uint64_t i = (step - p->mark_base) / p->mark_every;
        if (i >= p->n_marks)
            i = p->n_marks - 1;
        for (;; i--) {
            uint64_t ms = p->mark_base + i * p->mark_every;
            if (have && ms <= best)
                break;
            if (p->mark_ok[i]) {
                have = 1;
                best = ms;
                st = &p->mark_st[i];
                in = &p->mark_in[i];
                break;
            }
            if (i == 0)
                break;
        }
    }
    if (!have) { /* only without keyframes: the start, which is step 0 */
        restore(p, NULL, &r->kf[0].inputs, p->first);
    } else if (in) {
        restore(p, st, in, best);
    }
    while (p->step < step)
        step_once(p, NULL);
    return 0;
}
