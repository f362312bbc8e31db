/*
 * world.c: one step of the whole site. Actuators turn levers into axis motion (within speed,
 * acceleration and joint limits; seed 002's tanh ramp as a prescribed profile; heave
 * compensation by crane or winch, seed 003 eq. 25-26), the kinematic chain places the rope
 * tips, dynamics.c moves the suspended bodies, then the load moment limiter (chart.c),
 * completion (here) and the collision checks (collision.c) run once per step and report
 * events (events.c). The world owns a copy of its scenario; world_state is plain data,
 * hashed for determinism. The queries at the end (frames, tips, hook, inverse kinematics,
 * energy) are the public face of kinematics.c and dynamics.c for a world's current state.
 */
#include "sim_local.h"

#include <stdlib.h>

#define REST_SPEED 0.05 /* m/s and rad/s under which a load counts as resting */

/* The rope tips, their velocities (zero here; world_step() differences them) and angular
 * velocities at time t. The cranes' frames are left in `frames`, which world_step() uses
 * after its last substep instead of computing them again. */
enum { PARTS_NONE, PARTS_NEEDED, PARTS_ALL };

static void kin_compute(world *w, sim_kin *k, double t, sim_frameset *frames, int parts)
{
    const scenario *s = &w->def;
    for (int c = 0; c < s->n_cranes; c++) {
        const crane_def *cd = &s->cranes[c];
        const crane_state *cs = &w->st.crane[c];
        xform *f = frames[c].f;
        sim_kin_frames(s, c, cs->q, t, f);
        /* Angular velocity of each DH frame: the sum of the revolute rates about their axes
         * (frame i's z axis is joint i's axis in the modified convention). */
        vec3 om[SIM_MAX_AXES + 1];
        vec3 acc = v3(0, 0, 0);
        om[0] = acc;
        for (int a = 0; a < cd->n_axes; a++) {
            if (cd->axes[a].kind == AXIS_REVOLUTE)
                acc = v3madd(acc, xaxis(&f[a + 1], 2), cs->qd[a]);
            om[a + 1] = acc;
        }
        for (int i = 0; i < cd->n_tips; i++) {
            const tip_def *td = &cd->tips[i];
            k->tip[c][i] = xapply(&f[td->frame + 1], td->offset);
            k->tipv[c][i] = v3(0, 0, 0);
            k->tipw[c][i] = om[td->frame + 1];
        }
        /* The parts' boxes, for the contacts of the bodies; their velocities are differenced
         * by parts_motion(). */
        for (int p = 0; p < cd->n_parts; p++) {
            if (parts == PARTS_NONE || (parts == PARTS_NEEDED && !w->part_needed[c][p]))
                continue;
            w->parts.box[c][p] = sim_collision_part_box(s, c, p, f);
            w->parts.w[c][p] = om[cd->parts[p].frame + 1];
        }
    }
    if (parts == PARTS_ALL)
        w->parts_valid = 1;
}

/* The crane parts' velocities over a substep of h, from where their boxes were before. */
static void parts_motion(world *w, double h)
{
    const scenario *s = &w->def;
    for (int c = 0; c < s->n_cranes; c++)
        for (int p = 0; p < s->cranes[c].n_parts; p++)
            if (w->part_needed[c][p])
                w->parts.v[c][p] =
                    v3scale(v3sub(w->parts.box[c][p].c, w->part_c_prev[c][p]), 1.0 / h);
}

static void ropes_follow_hoists(world *w)
{
    const scenario *s = &w->def;
    for (int r = 0; r < s->n_ropes; r++) {
        const rope_def *rd = &s->ropes[r];
        if (rd->kind == ROPE_HOIST && rd->crane >= 0 && rd->hoist_axis >= 0)
            w->st.rope[r].length0_m = w->st.crane[rd->crane].q[rd->hoist_axis];
    }
}

world *world_create(const scenario *s)
{
    if (!s)
        return NULL;
    world *w = calloc(1, sizeof *w);
    if (!w)
        return NULL;
    memcpy(&w->def, s, sizeof *s);
    for (int c = 0; c < w->def.n_cranes; c++) {
        crane_def *cd = &w->def.cranes[c];
        cd->cos_yaw = cos(cd->yaw);
        cd->sin_yaw = sin(cd->yaw);
        cd->trig_ready = 1;
    }
    for (int c = 0; c < w->def.n_cranes; c++)
        for (int a = 0; a < w->def.cranes[c].n_axes; a++) {
            axis_def *ax = &w->def.cranes[c].axes[a];
            ax->cos_alpha = cos(ax->alpha);
            ax->sin_alpha = sin(ax->alpha);
            ax->trig_ready = 1;
        }
    for (int b = 0; b < s->n_bodies; b++) {
        const body_def *bd = &s->bodies[b];
        w->inv_mass[b] = bd->mass_kg > 0 ? 1.0 / bd->mass_kg : 0;
        vec3 I = bd->inertia;
        if (!(I.x > 0 && I.y > 0 && I.z > 0)) {
            double m = bd->mass_kg, a = 2 * bd->half.x, b2 = 2 * bd->half.y, c = 2 * bd->half.z;
            I = v3(m * (b2 * b2 + c * c) / 12, m * (a * a + c * c) / 12,
                   m * (a * a + b2 * b2) / 12);
        }
        w->inertia[b] = I;
    }
    for (int r = 0; r < s->n_ropes; r++)
        if (s->ropes[r].bottom.kind == END_BODY)
            w->n_support[s->ropes[r].bottom.a]++;
    if (sim_grid_build(&w->grid, &w->def) != 0 || sim_dyn_init(w) != 0) {
        world_destroy(w);
        return NULL;
    }
    world_reset(w);
    return w;
}

void world_destroy(world *w)
{
    if (!w)
        return;
    sim_dyn_deinit(w);
    sim_grid_free(&w->grid);
    free(w);
}

void world_reset(world *w)
{
    const scenario *s = &w->def;
    world_state *st = &w->st;
    memset(st, 0, sizeof *st);
    sim_event_clear(&w->events);
    st->wind = s->wind;
    st->heave_comp = s->heave_comp;
    st->winch_comp_lag_s = s->winch_comp_lag_s;
    for (int c = 0; c < s->n_cranes; c++) {
        const crane_def *cd = &s->cranes[c];
        st->crane[c].chart = cd->chart;
        for (int a = 0; a < cd->n_axes; a++)
            st->crane[c].q[a] = cd->axes[a].q0;
    }
    /* A prescribed profile is defined for all time: the drive starts on it, at v(0). */
    for (int i = 0; i < s->n_profiles; i++) {
        const profile_def *pr = &s->profiles[i];
        if (pr->enabled && pr->crane >= 0 && pr->crane < s->n_cranes && pr->axis >= 0)
            st->crane[pr->crane].qd[pr->axis] =
                0.5 * pr->v_end * (1.0 + tanh((0.0 - pr->t_mid) / pr->tau));
    }
    for (int b = 0; b < s->n_bodies; b++) {
        body_state *bs = &st->body[b];
        bs->x = s->bodies[b].position;
        const body_def *bd = &s->bodies[b];
        bs->q =
            qmul(qyaw(bd->yaw), qmul(qaxis(v3(0, 1, 0), bd->pitch), qaxis(v3(1, 0, 0), bd->roll)));
    }
    for (int r = 0; r < s->n_ropes; r++) {
        st->rope[r].length0_m = s->ropes[r].length0;
        st->rope[r].off_hook = s->ropes[r].rigging == RIG_UNHOOKED;
        st->rope[r].slack = st->rope[r].off_hook;
    }
    /* Hoists start at the length their ropes were given. */
    for (int r = s->n_ropes - 1; r >= 0; r--) {
        const rope_def *rd = &s->ropes[r];
        if (rd->kind == ROPE_HOIST && rd->crane >= 0 && rd->hoist_axis >= 0)
            st->crane[rd->crane].q[rd->hoist_axis] = rd->length0;
    }
    sim_kin k;
    sim_frameset frames[SIM_MAX_CRANES];
    memset(&w->parts, 0, sizeof w->parts);
    memset(w->asleep, 0, sizeof w->asleep); /* the first step decides */
    w->kin_valid = 0;
    w->coll_valid = 0;
    kin_compute(w, &k, 0, frames, PARTS_ALL);
    sim_dyn_part_candidates(w, s->dt);
    if (s->prestretch)
        sim_dyn_prestretch(w, &k);
    ropes_follow_hoists(w);
    sim_dyn_sway(w, &k);
    /* One zero-length substep fills rope tensions and contact forces consistently. */
    sim_dyn_candidates(w, s->dt);
    sim_dyn_begin_step(w, -1);
    sim_dyn_substep(w, &k, &k, 0.0);
    sim_dyn_slack_lengths(w, &k);
    sim_chart_lmi_start(w);
}

static const profile_def *find_profile(const scenario *s, int c, int a)
{
    for (int i = 0; i < s->n_profiles; i++)
        if (s->profiles[i].enabled && s->profiles[i].crane == c && s->profiles[i].axis == a)
            return &s->profiles[i];
    return NULL;
}

/* Vertical speed of tip 0 caused by the deck alone, at time t (m/s). */
static double deck_tip_vz(const world *w, int c, double t)
{
    const double d = 1e-3;
    vec3 a = sim_kin_tip(&w->def, c, w->st.crane[c].q, t - d, 0);
    vec3 b = sim_kin_tip(&w->def, c, w->st.crane[c].q, t + d, 0);
    return (b.z - a.z) / (2 * d);
}

static void actuate(world *w, const world_inputs *in, double h, int *limit_hit)
{
    const scenario *s = &w->def;
    world_state *st = &w->st;
    double t = st->t;
    for (int c = 0; c < s->n_cranes; c++) {
        const crane_def *cd = &s->cranes[c];
        crane_state *cs = &st->crane[c];
        uint32_t sw = in->crane[c].switches;
        cs->switches = sw;
        int lmi_block = cs->cutout && !(sw & SIM_SW_LMI_BYPASS);
        double vcmd[SIM_MAX_AXES] = {0};
        for (int a = 0; a < cd->n_axes; a++) {
            double lever = in->crane[c].lever[a];
            if (!isfinite(lever))
                lever = 0;
            lever = sim_clamp(lever, -1.0, 1.0); /* finite here: as fmax(-1, fmin(1, lever)) */
            if (sw & SIM_SW_HALT)
                lever = 0;
            double vmax = cd->axes[a].v_max;
            if ((sw & SIM_SW_HOIST_FAST) && cd->axes[a].v_max_fast > 0)
                vmax = cd->axes[a].v_max_fast;
            vcmd[a] = lever * vmax;
            if (lmi_block && cd->axes[a].moment_sign * vcmd[a] > 0)
                vcmd[a] = 0;
        }
        int comp_crane =
            st->heave_comp == HEAVE_COMP_CRANE && cd->on_deck && s->deck.enabled && cd->n_tips > 0;
        if (comp_crane) {
            /* Seed 003 eq. 25: move the joints so the tip stays where it is held; the
             * operator's levers move the held point. Solved for the end of the substep. */
            if (!st->hoist_ref_valid[c]) {
                vec3 p = sim_kin_tip(s, c, cs->q, t, 0);
                st->hoist_ref[c][0] = p.x;
                st->hoist_ref[c][1] = p.y;
                st->hoist_ref[c][2] = p.z;
                st->hoist_ref_valid[c] = 1;
            }
            double qn[SIM_MAX_AXES];
            memcpy(qn, cs->q, sizeof qn);
            for (int a = 0; a < cd->n_axes; a++)
                if (sim_axis_is_dh(cd->axes[a].kind))
                    qn[a] += vcmd[a] * h;
            vec3 moved = v3sub(sim_kin_tip(s, c, qn, t + h, 0), sim_kin_tip(s, c, cs->q, t + h, 0));
            vec3 ref =
                v3add(v3(st->hoist_ref[c][0], st->hoist_ref[c][1], st->hoist_ref[c][2]), moved);
            st->hoist_ref[c][0] = ref.x;
            st->hoist_ref[c][1] = ref.y;
            st->hoist_ref[c][2] = ref.z;
            double dq[SIM_MAX_AXES];
            sim_kin_ik_step(s, c, cs->q, t + h, 0, v3sub(ref, sim_kin_tip(s, c, cs->q, t + h, 0)),
                            dq);
            for (int a = 0; a < cd->n_axes; a++)
                if (sim_axis_is_dh(cd->axes[a].kind))
                    vcmd[a] = dq[a] / h;
        } else {
            st->hoist_ref_valid[c] = 0;
        }
        for (int a = 0; a < cd->n_axes; a++) {
            const axis_def *ax = &cd->axes[a];
            double v = vcmd[a];
            if (ax->kind == AXIS_HOIST && st->heave_comp == HEAVE_COMP_WINCH && cd->on_deck &&
                s->deck.enabled)
                v += deck_tip_vz(w, c, t - st->winch_comp_lag_s); /* seed 003 eq. 26, delayed */
            double qd = cs->qd[a], qd_new;
            const profile_def *pr = find_profile(s, c, a);
            if (pr && !(cs->switches & SIM_SW_HALT)) {
                /* Seed 002 eq. 3.1.15: the drive follows the tanh ramp with a high gain. */
                double target = 0.5 * pr->v_end * (1.0 + tanh((t - pr->t_mid) / pr->tau));
                double acc = pr->gain * (target - qd);
                if (ax->a_max > 0)
                    acc = fmax(-ax->a_max, fmin(ax->a_max, acc));
                qd_new = qd + acc * h;
            } else {
                double dv = v - qd;
                /* A cut-out stops a moment-raising motion on a ramp of half the drive's
                 * deceleration (SIM_LMI_BRAKE): a full-rate stop of a luffing boom bounced
                 * the load on its rope by 4 % of its weight (chart.c plans the stop). */
                double am = cs->cutout && !(sw & SIM_SW_LMI_BYPASS) && ax->moment_sign * qd > 0
                                ? ax->a_max * SIM_LMI_BRAKE
                                : ax->a_max;
                /* As fmax(-am h, fmin(am h, dv)) without the calls: a NaN dv gives am h. */
                if (ax->a_max > 0)
                    dv = isnan(dv) ? am * h : sim_clamp(dv, -am * h, am * h);
                qd_new = qd + dv;
            }
            /* Soft stop: never faster than the limit lets it brake in time, sqrt(2 a room)
             * (compared squared: the root is taken only when it binds). */
            if (ax->a_max > 0) {
                double room = qd_new > 0 ? ax->q_max - cs->q[a] : cs->q[a] - ax->q_min;
                double v2 = 2.0 * ax->a_max * (room > 0 ? room : 0.0); /* a NaN room: 0 */
                if (qd_new * qd_new > v2)
                    qd_new = qd_new > 0 ? sqrt(v2) : -sqrt(v2);
            }
            /* Semi-implicit: the position follows the new rate, so a rate computed to reach
             * a position (heave compensation) reaches it. */
            double qn = cs->q[a] + qd_new * h;
            int lim = 0;
            if (qn >= ax->q_max) {
                qn = ax->q_max;
                if (qd_new > 0)
                    qd_new = 0;
                lim = v > 0;
            } else if (qn <= ax->q_min) {
                qn = ax->q_min;
                if (qd_new < 0)
                    qd_new = 0;
                lim = v < 0;
            }
            if (lim && !cs->at_limit[a])
                limit_hit[c * SIM_MAX_AXES + a] = 1;
            cs->at_limit[a] = lim;
            cs->qdd[a] = h > 0 ? (qd_new - qd) / h : 0;
            cs->qd[a] = qd_new;
            cs->q[a] = qn;
        }
    }
    ropes_follow_hoists(w);
}

static double wrap_pi(double a)
{
    return a - 2.0 * M_PI * floor((a + M_PI) / (2.0 * M_PI));
}

static void completion_update(world *w, double dt)
{
    const scenario *s = &w->def;
    for (int i = 0; i < s->n_targets; i++) {
        const target_def *td = &s->targets[i];
        if (w->st.completed[i] || td->load < 0)
            continue;
        const body_state *bs = &w->st.body[td->load];
        const body_def *bd = &s->bodies[td->load];
        /* A place on the deck is where the deck has carried it, and a load rests there when it
         * moves as the deck does at its centre. */
        vec3 at = td->position, v = bs->v, om = bs->w;
        double yaw = td->yaw;
        if (td->on_deck && s->deck.enabled) {
            sim_deck_motion dm;
            sim_kin_deck_motion(s, w->st.t, &dm);
            at = xapply(&dm.x, td->position);
            yaw += atan2(dm.x.r[3], dm.x.r[0]);
            v = v3sub(v, v3add(dm.v, v3cross(dm.w, v3sub(bs->x, dm.o))));
            om = v3sub(om, dm.w);
        }
        vec3 d = v3sub(bs->x, at);
        double horiz = sqrt(d.x * d.x + d.y * d.y);
        /* A box looks the same turned half a revolution. */
        double dyaw = wrap_pi(qheading(bs->q) - yaw);
        if (fabs(dyaw) > M_PI / 2)
            dyaw = wrap_pi(dyaw + M_PI);
        int inside =
            horiz <= td->pos_tol_m && fabs(d.z) <= td->pos_tol_m && fabs(dyaw) <= td->yaw_tol_rad;
        int resting = bs->support_n >= 0.5 * bd->mass_kg * s->gravity && v3len(v) < REST_SPEED &&
                      v3len(om) < REST_SPEED;
        if (inside && resting) {
            w->st.settle_t[i] += dt;
            if (w->st.settle_t[i] + 1e-9 >= td->settle_s) {
                w->st.completed[i] = 1;
                /* The member is set: the rigger unhooks its slings. */
                for (int r = 0; r < s->n_ropes; r++)
                    if (s->ropes[r].rigging != RIG_FIXED && s->ropes[r].bottom.a == td->load) {
                        w->st.rope[r].off_hook = 1;
                        w->st.rope[r].tension_n = 0;
                        w->st.rope[r].slack = 1;
                    }
                sim_event_emit(&w->events, w->st.tick, EV_COMPLETE, bd->id, td->id, bs->x,
                               sqrt(v3dot(d, d)));
            }
        } else {
            w->st.settle_t[i] = 0;
        }
    }
}

static int state_finite(const world *w)
{
    for (int b = 0; b < w->def.n_bodies; b++) {
        const body_state *bs = &w->st.body[b];
        if (!v3finite(bs->x) || !v3finite(bs->v) || !v3finite(bs->w) || !isfinite(bs->q.w))
            return 0;
    }
    return 1;
}

/* What a step changes before its finiteness check, kept to undo a step that went
 * non-finite: the time, the forces flag, the held tips of heave compensation, and the
 * scenario's cranes, bodies and ropes (actuate() and the substeps touch nothing else). A fifth of
 * the whole state's 5.6 kB for the default scenario, so the copy no longer stands out in a profile
 * of the server. */
typedef struct {
    double t;
    int forces_valid;
    double hoist_ref[SIM_MAX_CRANES][3];
    int hoist_ref_valid[SIM_MAX_CRANES];
    crane_state crane[SIM_MAX_CRANES];
    body_state body[SIM_MAX_BODIES];
    rope_state rope[SIM_MAX_ROPES];
} step_undo;

static void undo_save(const world *w, step_undo *u)
{
    const scenario *s = &w->def;
    u->t = w->st.t;
    u->forces_valid = w->st.forces_valid;
    memcpy(u->hoist_ref, w->st.hoist_ref, sizeof u->hoist_ref);
    memcpy(u->hoist_ref_valid, w->st.hoist_ref_valid, sizeof u->hoist_ref_valid);
    memcpy(u->crane, w->st.crane, sizeof u->crane[0] * (size_t)s->n_cranes);
    memcpy(u->body, w->st.body, sizeof u->body[0] * (size_t)s->n_bodies);
    memcpy(u->rope, w->st.rope, sizeof u->rope[0] * (size_t)s->n_ropes);
}

static void undo_restore(world *w, const step_undo *u)
{
    const scenario *s = &w->def;
    w->st.t = u->t;
    w->st.forces_valid = u->forces_valid;
    memcpy(w->st.hoist_ref, u->hoist_ref, sizeof u->hoist_ref);
    memcpy(w->st.hoist_ref_valid, u->hoist_ref_valid, sizeof u->hoist_ref_valid);
    memcpy(w->st.crane, u->crane, sizeof u->crane[0] * (size_t)s->n_cranes);
    memcpy(w->st.body, u->body, sizeof u->body[0] * (size_t)s->n_bodies);
    memcpy(w->st.rope, u->rope, sizeof u->rope[0] * (size_t)s->n_ropes);
}

/* The operator's selectors act on a change from the previous step's switches, so a mode
 * set by a world operation since stays until the selector moves (sim.h). */
static void selectors_apply(world *w, const world_inputs *in)
{
    for (int c = 0; c < w->def.n_cranes; c++) {
        uint32_t sw = in->crane[c].switches, was = w->st.crane[c].switches;
        if (!sim_switches_valid(sw))
            continue;
        if ((sw ^ was) & SIM_SW_HEAVE_MASK)
            w->st.heave_comp = (heave_comp_mode)((sw & SIM_SW_HEAVE_MASK) >> SIM_SW_HEAVE_SHIFT);
        if (((sw ^ was) & SIM_SW_CONFIG_ALT) && w->def.cranes[c].n_charts > 1)
            w->st.crane[c].chart = (sw & SIM_SW_CONFIG_ALT) ? 1 : 0;
    }
}

/* The rigger hooks an unhooked sling on when the hook block is over its load (no more than
 * HOOK_ON_REACH_M to the side of the load's centre), within the sling's length of its
 * attachment point (so the leg goes on slack) and moving slower than HOOK_ON_SPEED: as a
 * rigger waits for the block to be lowered to them and to steady. A load whose target is
 * complete stays off. */
#define HOOK_ON_REACH_M 0.5
#define HOOK_ON_SPEED 0.2
static void rigging_update(world *w)
{
    const scenario *s = &w->def;
    /* A load's rigged legs go on together, when every one of them reaches: a rigger does
     * not lift a member by one leg of its sling. */
    for (int r = 0; r < s->n_ropes; r++) {
        const rope_def *rd = &s->ropes[r];
        if (rd->rigging == RIG_FIXED || !w->st.rope[r].off_hook)
            continue;
        int load = rd->bottom.a, hook_b = rd->top.a, first = 1, done = 0;
        for (int q = 0; q < r; q++)
            if (s->ropes[q].rigging != RIG_FIXED && w->st.rope[q].off_hook &&
                s->ropes[q].bottom.a == load && s->ropes[q].top.a == hook_b)
                first = 0;
        for (int i = 0; i < s->n_targets; i++)
            if (s->targets[i].load == load && w->st.completed[i])
                done = 1;
        if (!first || done)
            continue;
        const body_state *hook = &w->st.body[hook_b];
        const body_state *lb = &w->st.body[load];
        vec3 c = v3sub(hook->x, lb->x);
        if (c.z <= 0 || sqrt(c.x * c.x + c.y * c.y) > HOOK_ON_REACH_M ||
            v3len(hook->v) >= HOOK_ON_SPEED)
            continue;
        int reach = 1;
        for (int q = r; q < s->n_ropes; q++) {
            const rope_def *qd = &s->ropes[q];
            if (qd->rigging == RIG_FIXED || !w->st.rope[q].off_hook || qd->bottom.a != load ||
                qd->top.a != hook_b)
                continue;
            vec3 pb = v3add(lb->x, qrot(lb->q, qd->bottom.point));
            if (v3len(v3sub(hook->x, pb)) > qd->length0)
                reach = 0;
        }
        if (!reach)
            continue;
        for (int q = r; q < s->n_ropes; q++) {
            const rope_def *qd = &s->ropes[q];
            if (qd->rigging == RIG_FIXED || !w->st.rope[q].off_hook || qd->bottom.a != load ||
                qd->top.a != hook_b)
                continue;
            w->st.rope[q].off_hook = 0;
            w->st.rope[q].length0_m = qd->length0;
        }
        w->st.forces_valid = 0;
    }
}

/* Does crane c hold still through the coming step with these inputs? Every axis at rest and
 * its lever at zero (or the halt switch on), no prescribed profile driving one, and not on
 * a moving deck: then actuate() leaves its axes, and so its tips and parts, where they are. */
static int crane_still(const world *w, int c, const world_inputs *in)
{
    const scenario *s = &w->def;
    const crane_def *cd = &s->cranes[c];
    const crane_state *cs = &w->st.crane[c];
    if (cd->on_deck && s->deck.enabled)
        return 0;
    for (int i = 0; i < s->n_profiles; i++)
        if (s->profiles[i].enabled && s->profiles[i].crane == c)
            return 0;
    int halt = (in->crane[c].switches & SIM_SW_HALT) != 0;
    for (int a = 0; a < cd->n_axes; a++) {
        double lever = in->crane[c].lever[a];
        if (!isfinite(lever) || halt)
            lever = 0;
        if (cs->qd[a] != 0 || lever != 0)
            return 0;
    }
    return 1;
}

void world_step(world *w, const world_inputs *in, double dt)
{
    sim_event_clear(&w->events);
    if (!(dt > 0) || !isfinite(dt) || w->st.paused)
        return;
    static const world_inputs none;
    if (!in)
        in = &none;
    selectors_apply(w, in);
    step_undo before;
    undo_save(w, &before);
    const scenario *s = &w->def;
    double t0 = w->st.t;
    int limit_hit[SIM_MAX_CRANES * SIM_MAX_AXES] = {0};
    /* The tips at the start and the end of the substep, swapped after each (no copies). */
    sim_kin kin_buf[2];
    sim_kin *k0 = &kin_buf[0], *k1 = &kin_buf[1];
    sim_frameset frames[SIM_MAX_CRANES];
    /* The parts' boxes at the end of the last step are the boxes at this step's start (same
     * axis values, same time), unless the state was replaced since. */
    if (w->kin_valid && w->parts_valid) {
        /* As kin_compute() would make them: the tips' velocities are differenced below. */
        *k0 = w->kin_end;
        memset(k0->tipv, 0, sizeof k0->tipv);
    } else {
        kin_compute(w, k0, t0, frames, w->parts_valid ? PARTS_NONE : PARTS_ALL);
    }
    for (int c = 0; c < s->n_cranes; c++)
        for (int p = 0; p < s->cranes[c].n_parts; p++)
            w->parts.v[c][p] = v3(0, 0, 0); /* parts_motion() sets it after each substep */
    sim_dyn_part_candidates(w, dt);
    unsigned char still[SIM_MAX_CRANES];
    for (int c = 0; c < s->n_cranes; c++)
        still[c] = (unsigned char)crane_still(w, c, in);
    sim_dyn_sleep(w, dt, still);
    sim_dyn_candidates(w, dt);
    sim_dyn_sway(w, k0);
    int n = sim_dyn_substeps(w, k0, dt);
    /* Contacts are kept from one substep to the next; a step of one substep keeps none. */
    sim_dyn_begin_step(w, n > 1 ? dt : -1);
    double h = dt / n;
    for (int i = 0; i < n; i++) {
        actuate(w, in, h, limit_hit);
        /* the last substep ends exactly at t0 + dt, where the frames are reused below */
        double t1 = i == n - 1 ? t0 + dt : t0 + (i + 1) * h;
        for (int c = 0; c < s->n_cranes; c++)
            for (int p = 0; p < s->cranes[c].n_parts; p++)
                if (w->part_needed[c][p])
                    w->part_c_prev[c][p] = w->parts.box[c][p].c;
        kin_compute(w, k1, t1, frames, i == n - 1 ? PARTS_ALL : PARTS_NEEDED);
        parts_motion(w, h);
        for (int c = 0; c < s->n_cranes; c++)
            for (int p = 0; p < s->cranes[c].n_tips; p++) {
                k1->tipv[c][p] = v3scale(v3sub(k1->tip[c][p], k0->tip[c][p]), 1.0 / h);
                k0->tipv[c][p] = k1->tipv[c][p];
            }
        sim_dyn_substep(w, k0, k1, h);
        w->st.t = t1;
        sim_kin *kt = k0;
        k0 = k1;
        k1 = kt;
    }
    w->st.t = t0 + dt;
    sim_dyn_slack_lengths(w, k0);
    w->kin_end = *k0; /* the last substep's end */
    w->kin_valid = 1;
    if (!state_finite(w)) {
        /* Never let a non-finite number escape a step: undo it and bring the bodies to
         * rest where they were. */
        undo_restore(w, &before);
        for (int b = 0; b < s->n_bodies; b++) {
            w->st.body[b].v = v3(0, 0, 0);
            w->st.body[b].w = v3(0, 0, 0);
        }
        w->st.faults++;
        w->st.t = t0 + dt;
        w->kin_valid = 0;                     /* the axes went back: the tips are computed afresh */
        for (int c = 0; c < s->n_cranes; c++) /* the axes went back too */
            sim_kin_frames(s, c, w->st.crane[c].q, w->st.t, frames[c].f);
        for (int c = 0; c < s->n_cranes; c++)
            for (int p = 0; p < s->cranes[c].n_parts; p++)
                w->parts.box[c][p] = sim_collision_part_box(s, c, p, frames[c].f);
    }
    w->st.tick++;
    for (int c = 0; c < s->n_cranes; c++)
        for (int a = 0; a < s->cranes[c].n_axes; a++)
            if (limit_hit[c * SIM_MAX_AXES + a])
                sim_event_emit(&w->events, w->st.tick, EV_LIMIT_REACHED, s->cranes[c].id,
                               s->cranes[c].axes[a].id, v3(0, 0, 0), w->st.crane[c].q[a]);
    sim_chart_lmi_step(w, frames, dt);
    completion_update(w, dt);
    rigging_update(w);
    sim_collision_update(w, frames);
}

const sim_event *world_events(const world *w, int *n)
{
    if (n)
        *n = w->events.n;
    return w->events.ev;
}

const scenario *world_scenario(const world *w)
{
    return &w->def;
}

const world_state *world_get_state(const world *w)
{
    return &w->st;
}

void world_set_state(world *w, const world_state *st)
{
    memcpy(&w->st, st, sizeof *st);
    w->parts_valid = 0;
    w->kin_valid = 0;
    w->coll_valid = 0;
}

void world_set_wind(world *w, const wind_def *wind)
{
    if (!wind || !isfinite(wind->speed_mps) || !isfinite(wind->direction_rad) ||
        !isfinite(wind->gust_amp_mps) || !isfinite(wind->gust_period_s) ||
        !isfinite(wind->air_density) || !isfinite(wind->turb_sigma_mps) ||
        !isfinite(wind->turb_length_m) || !isfinite(wind->gust_start_s) ||
        !isfinite(wind->gust_rise_s) || !isfinite(wind->gust_peak_mps) ||
        !isfinite(wind->gust_duration_s))
        return;
    w->st.wind = *wind;
}

vec3 world_wind_now(const world *w)
{
    if (wind_turb_matches(&w->turb, &w->st.wind))
        return wind_at(&w->st.wind, &w->turb, w->st.t);
    wind_turb wt;
    wind_turb_init(&wt, &w->st.wind);
    return wind_at(&w->st.wind, &wt, w->st.t);
}

void world_set_heave_comp(world *w, heave_comp_mode mode, double lag_s)
{
    if (mode < HEAVE_COMP_OFF || mode > HEAVE_COMP_WINCH)
        return;
    w->st.heave_comp = mode;
    if (isfinite(lag_s) && lag_s >= 0)
        w->st.winch_comp_lag_s = lag_s;
}

void world_set_lmi_drift(world *w, int crane, double pct)
{
    if (!(pct >= -90.0 && pct <= 900.0) || crane < -1 || crane >= w->def.n_cranes)
        return;
    for (int c = 0; c < w->def.n_cranes; c++)
        if (crane < 0 || c == crane)
            w->st.crane[c].lmi_drift_pct = pct;
}

void world_set_chart(world *w, int crane, int chart)
{
    if (crane < 0 || crane >= w->def.n_cranes || chart < 0 ||
        chart >= w->def.cranes[crane].n_charts)
        return;
    w->st.crane[crane].chart = chart;
}

uint64_t world_hash(const world *w)
{
    /* FNV-1a over the state's bytes. The state is only ever written field by field or by
     * memcpy into zeroed memory, so padding bytes are zero and the hash is stable. */
    const unsigned char *p = (const unsigned char *)&w->st;
    uint64_t h = 1469598103934665603ull;
    for (size_t i = 0; i < sizeof w->st; i++) {
        h ^= p[i];
        h *= 1099511628211ull;
    }
    return h;
}

xform world_crane_frame(const world *w, int crane, int k)
{
    return sim_kin_frame(&w->def, crane, w->st.crane[crane].q, w->st.t, k);
}

vec3 world_tip_position(const world *w, int crane, int tip)
{
    return sim_kin_tip(&w->def, crane, w->st.crane[crane].q, w->st.t, tip);
}

vec3 world_hook_position(const world *w, int crane)
{
    const scenario *s = &w->def;
    for (int r = 0; r < s->n_ropes; r++) {
        const rope_def *rd = &s->ropes[r];
        if (rd->kind != ROPE_HOIST || rd->crane != crane)
            continue;
        if (rd->bottom.kind == END_BODY)
            return w->st.body[rd->bottom.a].x;
    }
    if (s->cranes[crane].n_tips > 0)
        return world_tip_position(w, crane, 0);
    return s->cranes[crane].position;
}

int world_crane_ik(const world *w, int crane, int tip, vec3 target, double tol_m, double *q_out)
{
    if (crane < 0 || crane >= w->def.n_cranes)
        return SIM_EINVAL;
    return sim_kin_ik_solve(&w->def, crane, w->st.crane[crane].q, w->st.t, tip, target, tol_m,
                            q_out);
}

double world_energy(const world *w)
{
    return sim_dyn_energy(w);
}
