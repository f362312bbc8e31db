/*
 * kinematics.c: where the crane is. Placement on the site (and on a moving deck), the
 * Denavit-Hartenberg chain of each crane (seed 000 eq. 1-4, seed 001 eq. 7), tip positions,
 * the operating radius, and inverse kinematics by damped least squares on a numerical
 * Jacobian (seed 003 eq. 22-25 solve the same problem for the knuckle boom). Pure functions
 * of the scenario, the axis values and the time: the world calls them with its state, the
 * scenario loader with the initial axis values (default rope lengths), clients with the
 * values of a snapshot (sim_kin_frame_at()).
 */
#include "sim_local.h"

/* The deck's transform p -> o + heave z + R (p - o), R = RotX(roll) RotY(pitch), o the
 * origin, in closed form; sin and cos of the angles in sr, cr, sp, cp. */
static xform deck_xform(const deck_def *d, double heave, double sr, double cr, double sp,
                        double cp)
{
    /* RotX(r) RotY(p) = [cp, 0, sp; sr sp, cr, -sr cp; -cr sp, sr, cr cp] */
    xform x = {{cp, 0, sp, sr * sp, cr, -sr * cp, -cr * sp, sr, cr * cp}, {0, 0, 0}};
    vec3 o = d->origin, ro = xrotv(&x, o);
    x.p = v3(o.x - ro.x, o.y - ro.y, o.z + heave - ro.z);
    return x;
}

/* 1 when the deck rolls or pitches; a deck that only heaves (seed 003's case) is a
 * translation, with no trigonometry of angles that are always 0. */
static int deck_turns(const deck_def *d)
{
    return (d->roll_amp_rad != 0 && d->roll_period_s > 0) ||
           (d->pitch_amp_rad != 0 && d->pitch_period_s > 0);
}

xform sim_kin_deck(const scenario *s, double t)
{
    const deck_def *d = &s->deck;
    if (!d->enabled)
        return xident();
    double heave = 0;
    if (d->heave_period_s > 0)
        heave = d->heave_amp_m * sin(2.0 * M_PI * t / d->heave_period_s);
    if (!deck_turns(d))
        return xtrans(v3(0, 0, heave));
    double roll = 0, pitch = 0;
    if (d->roll_period_s > 0)
        roll = d->roll_amp_rad * sin(2.0 * M_PI * t / d->roll_period_s);
    if (d->pitch_period_s > 0)
        pitch = d->pitch_amp_rad * sin(2.0 * M_PI * t / d->pitch_period_s);
    return deck_xform(d, heave, sin(roll), cos(roll), sin(pitch), cos(pitch));
}

xform sim_kin_deck_at(const scenario *s, double t)
{
    return sim_kin_deck(s, t);
}

/* A point of the deck moves at heave' z + w x (p' - o - heave z), where the angular velocity
 * of RotX(roll) RotY(pitch) is w = roll' x + RotX(roll) pitch' y. */
void sim_kin_deck_motion(const scenario *s, double t, sim_deck_motion *m)
{
    const deck_def *d = &s->deck;
    m->v = v3(0, 0, 0);
    m->w = v3(0, 0, 0);
    m->o = d->origin;
    if (!d->enabled) {
        m->x = xident();
        return;
    }
    double heave = 0, roll = 0, rolld = 0, pitch = 0, pitchd = 0;
    if (d->heave_period_s > 0) {
        double om = 2.0 * M_PI / d->heave_period_s, ph = 2.0 * M_PI * t / d->heave_period_s;
        heave = d->heave_amp_m * sin(ph);
        m->v.z = d->heave_amp_m * om * cos(ph);
    }
    m->o.z += heave;
    if (!deck_turns(d)) {
        m->x = xtrans(v3(0, 0, heave));
        return;
    }
    if (d->roll_period_s > 0) {
        double om = 2.0 * M_PI / d->roll_period_s, ph = 2.0 * M_PI * t / d->roll_period_s;
        roll = d->roll_amp_rad * sin(ph);
        rolld = d->roll_amp_rad * om * cos(ph);
    }
    if (d->pitch_period_s > 0) {
        double om = 2.0 * M_PI / d->pitch_period_s, ph = 2.0 * M_PI * t / d->pitch_period_s;
        pitch = d->pitch_amp_rad * sin(ph);
        pitchd = d->pitch_amp_rad * om * cos(ph);
    }
    double sr = sin(roll), cr = cos(roll);
    m->x = deck_xform(d, heave, sr, cr, sin(pitch), cos(pitch));
    m->w = v3(rolld, pitchd * cr, pitchd * sr);
}

vec3 sim_kin_deck_reach(const scenario *s, const obstacle_def *o)
{
    const deck_def *d = &s->deck;
    if (!o->on_deck || !d->enabled)
        return v3(0, 0, 0);
    /* A turn by roll then pitch is a rotation by at most |roll| + |pitch|, which moves a
     * point r from the origin by at most r times that angle (the chord is under the arc);
     * the heave adds its amplitude upwards and downwards. */
    double r = v3len(v3sub(o->center, d->origin)) + v3len(o->half);
    double turn = r * (d->roll_amp_rad + d->pitch_amp_rad);
    return v3(turn, turn, turn + d->heave_amp_m);
}

/* The crane's base frame on the site (and on the deck, if it stands on one). */
static xform base_frame(const scenario *s, int crane, double t)
{
    const crane_def *c = &s->cranes[crane];
    double cy = c->trig_ready ? c->cos_yaw : cos(c->yaw);
    double sy = c->trig_ready ? c->sin_yaw : sin(c->yaw);
    xform base = {{cy, -sy, 0, sy, cy, 0, 0, 0, 1}, {0, 0, 0}};
    base.p = v3add(c->position, xrotv(&base, c->base_offset));
    if (c->on_deck) {
        xform deck = sim_kin_deck(s, t);
        base = xmul(&deck, &base);
    }
    return base;
}

/* One link of Craig's modified DH, RotX(alpha) TransX(a) RotZ(theta) TransZ(d), in closed
 * form (one matrix instead of four products). */
static xform dh_link(double a, double ca, double sa, double theta, double d)
{
    double ct = cos(theta), st = sin(theta);
    xform t = {{ct, -st, 0, st * ca, ct * ca, -sa, st * sa, ct * sa, ca}, {a, -sa * d, ca * d}};
    return t;
}

int sim_kin_frames(const scenario *s, int crane, const double *q, double t, xform *out)
{
    const crane_def *c = &s->cranes[crane];
    out[0] = base_frame(s, crane, t);
    int n = 0;
    for (int i = 0; i < c->n_axes; i++) {
        const axis_def *ax = &c->axes[i];
        if (ax->kind != AXIS_REVOLUTE && ax->kind != AXIS_PRISMATIC)
            break;
        double theta = ax->theta + (ax->kind == AXIS_REVOLUTE ? q[i] : 0.0);
        double d = ax->d + (ax->kind == AXIS_PRISMATIC ? q[i] : 0.0);
        double ca = ax->trig_ready ? ax->cos_alpha : cos(ax->alpha);
        double sa = ax->trig_ready ? ax->sin_alpha : sin(ax->alpha);
        xform link = dh_link(ax->a, ca, sa, theta, d);
        out[i + 1] = xmul(&out[i], &link);
        n = i + 1;
    }
    /* Frames past the chain (hoist, rotator) repeat the last one. */
    for (int i = n; i < c->n_axes; i++)
        out[i + 1] = out[n];
    return n;
}

xform sim_kin_frame(const scenario *s, int crane, const double *q, double t, int k)
{
    xform f[SIM_MAX_AXES + 1];
    const crane_def *c = &s->cranes[crane];
    if (k < 0)
        return base_frame(s, crane, t);
    sim_kin_frames(s, crane, q, t, f);
    if (k >= c->n_axes)
        k = c->n_axes - 1;
    return f[k + 1];
}

vec3 sim_kin_tip(const scenario *s, int crane, const double *q, double t, int tip)
{
    const tip_def *td = &s->cranes[crane].tips[tip];
    xform f = sim_kin_frame(s, crane, q, t, td->frame);
    return xapply(&f, td->offset);
}

double sim_kin_radius_frames(const scenario *s, int crane, const xform *f)
{
    const crane_def *c = &s->cranes[crane];
    if (c->n_tips == 0)
        return 0;
    const xform *ax = &f[c->radius_axis + 1];
    vec3 z = xaxis(ax, 2);
    vec3 d = v3sub(xapply(&f[c->tips[0].frame + 1], c->tips[0].offset), ax->p);
    vec3 radial = v3madd(d, z, -v3dot(d, z));
    return v3len(radial);
}

double sim_kin_radius(const scenario *s, int crane, const double *q, double t)
{
    xform f[SIM_MAX_AXES + 1];
    sim_kin_frames(s, crane, q, t, f);
    return sim_kin_radius_frames(s, crane, f);
}

void sim_kin_ik_step(const scenario *s, int crane, const double *q, double t, int tip, vec3 dp,
                     double *dq)
{
    const crane_def *c = &s->cranes[crane];
    double J[3][SIM_MAX_AXES] = {{0}};
    double qq[SIM_MAX_AXES];
    memcpy(qq, q, sizeof qq);
    vec3 p0 = sim_kin_tip(s, crane, q, t, tip);
    int n = 0;
    for (int i = 0; i < c->n_axes; i++) {
        dq[i] = 0;
        if (!sim_axis_is_dh(c->axes[i].kind))
            continue;
        n = i + 1;
        const double eps = 1e-6;
        qq[i] = q[i] + eps;
        vec3 p1 = sim_kin_tip(s, crane, qq, t, tip);
        qq[i] = q[i];
        J[0][i] = (p1.x - p0.x) / eps;
        J[1][i] = (p1.y - p0.y) / eps;
        J[2][i] = (p1.z - p0.z) / eps;
    }
    /* dq = J^T (J J^T + lambda^2 I)^-1 dp: well defined near singular poses too. */
    double A[3][3];
    for (int r = 0; r < 3; r++)
        for (int k = 0; k < 3; k++) {
            double sum = 0;
            for (int i = 0; i < n; i++)
                sum += J[r][i] * J[k][i];
            A[r][k] = sum + (r == k ? 1e-8 : 0.0);
        }
    double det = A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) -
                 A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
                 A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
    if (fabs(det) < 1e-300)
        return;
    double inv[3][3] = {{(A[1][1] * A[2][2] - A[1][2] * A[2][1]) / det,
                         (A[0][2] * A[2][1] - A[0][1] * A[2][2]) / det,
                         (A[0][1] * A[1][2] - A[0][2] * A[1][1]) / det},
                        {(A[1][2] * A[2][0] - A[1][0] * A[2][2]) / det,
                         (A[0][0] * A[2][2] - A[0][2] * A[2][0]) / det,
                         (A[0][2] * A[1][0] - A[0][0] * A[1][2]) / det},
                        {(A[1][0] * A[2][1] - A[1][1] * A[2][0]) / det,
                         (A[0][1] * A[2][0] - A[0][0] * A[2][1]) / det,
                         (A[0][0] * A[1][1] - A[0][1] * A[1][0]) / det}};
    double y[3], v[3] = {dp.x, dp.y, dp.z};
    for (int r = 0; r < 3; r++)
        y[r] = inv[r][0] * v[0] + inv[r][1] * v[1] + inv[r][2] * v[2];
    for (int i = 0; i < n; i++)
        dq[i] = J[0][i] * y[0] + J[1][i] * y[1] + J[2][i] * y[2];
}

xform sim_kin_frame_at(const scenario *s, int crane, const double *q, double t, int k)
{
    return sim_kin_frame(s, crane, q, t, k);
}

int sim_kin_ik_solve(const scenario *s, int crane, const double *q0, double t, int tip, vec3 target,
                     double tol_m, double *q_out)
{
    if (crane < 0 || crane >= s->n_cranes || tip < 0 || tip >= s->cranes[crane].n_tips)
        return SIM_EINVAL;
    const crane_def *c = &s->cranes[crane];
    double q[SIM_MAX_AXES] = {0};
    memcpy(q, q0, sizeof(double) * (size_t)c->n_axes);
    double best = INFINITY;
    for (int it = 0; it < 200; it++) {
        vec3 err = v3sub(target, sim_kin_tip(s, crane, q, t, tip));
        double e = v3len(err);
        if (e < best) {
            best = e;
            memcpy(q_out, q, sizeof(double) * (size_t)c->n_axes);
        }
        if (e < tol_m)
            return 0;
        double dq[SIM_MAX_AXES];
        sim_kin_ik_step(s, crane, q, t, tip, err, dq);
        for (int i = 0; i < c->n_axes; i++) {
            q[i] += dq[i];
            if (q[i] < c->axes[i].q_min)
                q[i] = c->axes[i].q_min;
            if (q[i] > c->axes[i].q_max)
                q[i] = c->axes[i].q_max;
        }
    }
    return best < tol_m ? 0 : SIM_EINVAL;
}
