/*
 * chart.c: rated capacity and the load moment limiter (seed 004 eq. 3). A load chart lists
 * the rated capacity against the radius; between listed radii the next longer radius
 * applies (the conservative chart rule) and beyond the last one the capacity is zero. The
 * limiter measures the load as a real one does, from the hoist ropes' tension plus the
 * crane's additional mass, filters it, and compares it with the active chart at the
 * current radius: warning at 90 %, cut-out at 100 %, 1 % hysteresis. world_step() calls it
 * once per step; actuate() in world.c applies the cut-out to the levers.
 *
 * Braking margin. A cut-out only zeroes the command, and the axis then brakes at a_max: a
 * boom luffing down at full speed runs on by v^2 / (2 a_max), and on a step chart the next
 * row can be 10 % lower (s4 ran on to 111 %). So the limiter judges the radius the crane
 * would stop at if it braked now: every axis moving the way that raises the load moment is
 * advanced by one step and its braking distance, and the chart is read there. The cut-out
 * comes that much earlier and the motion stops at the limit, not past it.
 *
 * Hysteresis. A chart is a step function of the radius, so a 1 % band on the percentage
 * alone is no band at a row's edge: a radius a millimetre either side of 36 m is 88 % or
 * 98 %. Each state is therefore released only when the percentage is 1 % below its
 * threshold at a radius 1 % longer too; a sway or a dither at a row's edge gives one
 * warning (one event) per real crossing.
 */
#include "sim_local.h"

#define LMI_FILTER_S 0.5 /* time constant of the load measurement, as an LMI filters it */
#define LMI_WARN_PCT 90.0
#define LMI_CUT_PCT 100.0
#define LMI_HYST_PCT 1.0
#define LMI_HYST_RADIUS 0.01 /* the same band in radius: released 1 % further out too */

double sim_chart_capacity_at(const crane_def *cd, int chart, double r)
{
    const chart_def *ch = &cd->charts[chart];
    for (int i = 0; i < ch->rows; i++)
        if (r <= ch->radius_m[i] + 1e-9)
            return ch->capacity_kg[i];
    return 0;
}

double sim_chart_capacity(const crane_def *c, double radius_m)
{
    if (c->n_charts <= 0)
        return 0;
    return sim_chart_capacity_at(c, c->chart >= 0 && c->chart < c->n_charts ? c->chart : 0,
                                 radius_m);
}

/* The load the limiter measures (kg): hoist rope tension / g + the additional mass. */
static double lmi_measure(const world *w, int c)
{
    const scenario *s = &w->def;
    double sum = 0;
    for (int r = 0; r < s->n_ropes; r++)
        if (s->ropes[r].kind == ROPE_HOIST && s->ropes[r].crane == c)
            sum += w->st.rope[r].tension_n;
    double kg = sum / s->gravity + s->cranes[c].additional_mass_kg;
    /* A drifting sensor (world_set_lmi_drift) scales what it reads. */
    return kg * (1.0 + w->st.crane[c].lmi_drift_pct / 100.0);
}

/* The measured load as a percentage of the active chart at radius r. */
static double lmi_pct_at(const world *w, int c, double r)
{
    const crane_def *cd = &w->def.cranes[c];
    const crane_state *cs = &w->st.crane[c];
    if (cd->n_charts == 0)
        return 0;
    double cap = sim_chart_capacity_at(cd, cs->chart, r);
    if (cap <= 0)
        return cs->load_kg > 0 ? 999.9 : 0;
    return 100.0 * cs->load_kg / cap;
}

static double lmi_pct(const world *w, int c)
{
    return lmi_pct_at(w, c, w->st.crane[c].radius_m);
}

/* The radius crane c would stop at if every axis moving the way that raises the load
 * moment braked now: one more step of travel, then v^2 / (2 a_max). The current radius
 * when nothing moves that way. */
static double lmi_stop_radius(const world *w, int c, double dt)
{
    const scenario *s = &w->def;
    const crane_def *cd = &s->cranes[c];
    const crane_state *cs = &w->st.crane[c];
    double q[SIM_MAX_AXES];
    int moving = 0;
    memcpy(q, cs->q, sizeof q);
    for (int a = 0; a < cd->n_axes; a++) {
        const axis_def *ax = &cd->axes[a];
        double v = cs->qd[a];
        if (!sim_axis_is_dh(ax->kind) || ax->moment_sign * v <= 0)
            continue;
        double a_brake = ax->a_max * SIM_LMI_BRAKE;
        double d = fabs(v) * dt + (a_brake > 0 ? v * v / (2.0 * a_brake) : 0.0);
        q[a] += v > 0 ? d : -d;
        q[a] = fmax(ax->q_min, fmin(ax->q_max, q[a]));
        moving = 1;
    }
    return moving ? sim_kin_radius(s, c, q, w->st.t) : cs->radius_m;
}

void sim_chart_lmi_start(world *w)
{
    const scenario *s = &w->def;
    for (int c = 0; c < s->n_cranes; c++) {
        crane_state *cs = &w->st.crane[c];
        cs->radius_m = sim_kin_radius(s, c, cs->q, 0);
        cs->load_kg = lmi_measure(w, c);
        cs->capacity_pct = lmi_pct(w, c);
        /* Warning and cut-out start clear: an overload present at the start is reported
         * by the first step like any other. */
    }
}

void sim_chart_lmi_step(world *w, const sim_frameset *frames, double dt)
{
    const scenario *s = &w->def;
    for (int c = 0; c < s->n_cranes; c++) {
        crane_state *cs = &w->st.crane[c];
        const crane_def *cd = &s->cranes[c];
        cs->radius_m = sim_kin_radius_frames(s, c, frames[c].f);
        double meas = lmi_measure(w, c);
        cs->load_kg += (meas - cs->load_kg) * (dt / (LMI_FILTER_S + dt));
        double pct = lmi_pct(w, c);
        cs->capacity_pct = pct;
        if (cd->n_charts == 0)
            continue;
        const char *chart = cd->charts[cs->chart].id;
        double r_stop = lmi_stop_radius(w, c, dt);
        double pct_stop = r_stop > cs->radius_m ? fmax(pct, lmi_pct_at(w, c, r_stop)) : pct;
        /* released only below the band at a 1 % longer radius too (see the top) */
        double pct_out = fmax(pct_stop, lmi_pct_at(w, c, fmax(r_stop, cs->radius_m) *
                                                             (1.0 + LMI_HYST_RADIUS)));
        if (!cs->warning && pct >= LMI_WARN_PCT) {
            cs->warning = 1;
            sim_event_emit(&w->events, w->st.tick, EV_OVERLOAD_WARNING, cd->id, chart, v3(0, 0, 0),
                           pct);
        }
        if (!cs->cutout && pct_stop >= LMI_CUT_PCT) {
            cs->cutout = 1;
            sim_event_emit(&w->events, w->st.tick, EV_OVERLOAD_CUTOUT, cd->id, chart, v3(0, 0, 0),
                           pct);
        }
        if (cs->cutout && pct_out < LMI_CUT_PCT - LMI_HYST_PCT)
            cs->cutout = 0;
        if (cs->warning && pct_out < LMI_WARN_PCT - LMI_HYST_PCT) {
            cs->warning = 0;
            sim_event_emit(&w->events, w->st.tick, EV_OVERLOAD_CLEAR, cd->id, chart, v3(0, 0, 0),
                           pct);
        }
    }
}
