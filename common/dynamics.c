/*
 * dynamics.c: the suspended system. Hook blocks are point masses, loads are rigid boxes
 * with full inertia, and ropes and sling legs are unilateral elastic lines (k = n E A / L,
 * seed 003 eq. 17-19) with axial damping as a ratio of critical (seed 003 eq. 20). The
 * pendulum modes get Caughey-style viscous damping (seed 000 eq. 20): a force opposing the
 * velocity of each hung body relative to its rope's top, across the rope, with coefficient
 * 2 zeta sqrt(g / l) m. For small angles this reduces to seed 000's linearised double
 * pendulum (eq. 18-19) with effective forces from the moving suspension point (eq. 21-24),
 * which the validation suite checks.
 *
 * Integration is velocity Verlet (kick-drift-kick), symplectic for the conservative part,
 * so an undamped pendulum keeps its energy over long runs. A step is split into substeps
 * small enough for the stiffest rope or contact (omega h <= 1). Contacts are penalty
 * springs at the load's corners and the hook's sphere, critically damped, with sticking
 * friction anchors so that a resting load neither jitters nor creeps.
 *
 * A load or hook at rest on the ground or on static supports, or hung from a crane that holds
 * still, with nothing that could reach it within the step, sleeps through the step
 * (sim_dyn_sleep()): it is neither integrated nor evaluated, and keeps its state bit for bit.
 * The rule is a function of the state and the step's levers at its start, so it is
 * deterministic; the substep count still counts it, so the bodies that are awake move exactly
 * as they would if it were awake too (nothing reaches it, so nothing it does can reach them).
 */
#include "sim_local.h"

#include <stdlib.h>

#define CONTACT_OMEGA 60.0 /* rad/s: natural frequency of a body on its contacts */
#define CONTACT_ZETA 1.0   /* critically damped: no bounce, no jitter */
/* The rotator's servo: natural frequency on the hook's own yaw inertia, and the torque of a
 * drive whose scenario gives none. */
#define ROTATOR_OMEGA 30.0
#define ROTATOR_TORQUE_DEFAULT 50000.0
/* Sleeping (sim_dyn_sleep()): a body sleeps when its points move slower than SLEEP_SPEED, its
 * net force and torque are under SLEEP_FORCE of its weight (times its half diagonal), and
 * nothing can come within SLEEP_GAP of it during the step; the drag of the strongest wind
 * the step can bring must be under SLEEP_FORCE of what friction holds (zero for a body that
 * only ropes hold). */
#define SLEEP_SPEED 1e-4 /* m/s */
#define SLEEP_FORCE 1e-3
#define SLEEP_GAP 0.1 /* m */
/* A contact of two boxes whose points cannot slide or turn more than MF_SLIDE against each
 * other within the step (at the speeds when it was found) keeps, for the step's later
 * substeps, its reference face and its points (fixed in the incident box), or its edge pair:
 * only the depths are measured again (sim_dyn_box_box()). */
#define MF_SLIDE 0.01 /* m */

typedef struct {
    vec3 f[SIM_MAX_BODIES];
    vec3 tau[SIM_MAX_BODIES];
} forces;

static int is_load(const world *w, int b)
{
    return w->def.bodies[b].kind == BODY_LOAD;
}

/* A hook turns only when it has a rotator (about z); a load turns freely. */
static int turns(const world *w, int b)
{
    const body_def *bd = &w->def.bodies[b];
    return bd->kind == BODY_LOAD || (bd->crane >= 0 && bd->rotator_axis >= 0);
}

/* A point fixed in body b (body frame): a load's turn with the body, a hook's with its yaw,
 * which its rotator sets (identity without one). */
static vec3 body_point_world(const world *w, int b, vec3 local)
{
    const body_state *bs = &w->st.body[b];
    return v3add(bs->x, qrot(bs->q, local));
}

vec3 sim_dyn_rope_end_pos(const world *w, const sim_kin *k, const rope_end *e)
{
    if (e->kind == END_TIP)
        return k->tip[e->a][e->b];
    return body_point_world(w, e->a, e->point);
}

static vec3 rope_end_vel(const world *w, const sim_kin *k, const rope_end *e, vec3 p)
{
    if (e->kind == END_TIP)
        return k->tipv[e->a][e->b];
    const body_state *bs = &w->st.body[e->a];
    return v3add(bs->v, v3cross(bs->w, v3sub(p, bs->x)));
}

static double rope_length0(const world *w, int r)
{
    return w->st.rope[r].length0_m;
}

double sim_dyn_rope_keff(const world *w, int r)
{
    const rope_def *rd = &w->def.ropes[r];
    double l0 = rope_length0(w, r);
    if (l0 < 1e-3)
        l0 = 1e-3;
    int n = rd->falls > 0 ? rd->falls : 1;
    return (double)n * rd->ea_n / l0;
}

static double end_mass(const world *w, const rope_end *e)
{
    if (e->kind == END_TIP)
        return INFINITY;
    return w->def.bodies[e->a].mass_kg;
}

double sim_dyn_turbulence(world *w, double t)
{
    /* The sines are made once per change of the wind (they depend on the wind_def alone). */
    if (!wind_turb_matches(&w->turb, &w->st.wind)) {
        wind_turb_init(&w->turb, &w->st.wind);
        w->turb_ok = 0;
    }
    double x = t * WIND_TURB_KNOT_HZ;
    int64_t k = (int64_t)floor(x);
    if (!w->turb_ok || k != w->turb_knot) {
        if (w->turb_ok && k == w->turb_knot + 1)
            w->turb_u0 = w->turb_u1;
        else
            w->turb_u0 = wind_turb_eval(&w->turb, (double)k / WIND_TURB_KNOT_HZ);
        w->turb_u1 = wind_turb_eval(&w->turb, (double)(k + 1) / WIND_TURB_KNOT_HZ);
        w->turb_knot = k;
        w->turb_ok = 1;
    }
    double f = x - (double)k;
    return w->turb_u0 + (w->turb_u1 - w->turb_u0) * f;
}

/* World-frame inverse inertia applied to a vector. */
static vec3 inv_inertia_apply(const world *w, int b, vec3 v)
{
    const body_state *bs = &w->st.body[b];
    vec3 I = w->inertia[b];
    vec3 l = qrotinv(bs->q, v);
    l = v3(l.x / I.x, l.y / I.y, l.z / I.z);
    return qrot(bs->q, l);
}

static vec3 inertia_apply(const world *w, int b, vec3 v)
{
    const body_state *bs = &w->st.body[b];
    vec3 I = w->inertia[b];
    vec3 l = qrotinv(bs->q, v);
    l = v3(l.x * I.x, l.y * I.y, l.z * I.z);
    return qrot(bs->q, l);
}

/* A grid query reports each obstacle once, so a list never holds more than the scenario's
 * obstacles, which is the room sim_dyn_init() gives it. */
static void cand_add(int i, void *ctx)
{
    sim_cand_list *cl = ctx;
    cl->idx[cl->n++] = i;
}

int sim_dyn_init(world *w)
{
    /* One spare entry: a scenario without obstacles still gets valid pointers. */
    size_t cap = (size_t)w->def.n_obstacles + 1;
    for (int b = 0; b < w->def.n_bodies; b++) {
        w->cand[b].n = 0;
        w->cand[b].idx = malloc(sizeof(int) * cap);
        if (!w->cand[b].idx)
            return SIM_ENOMEM;
    }
    w->reach.n = 0;
    w->reach.idx = malloc(sizeof(int) * cap);
    /* Every contact point one body can have at once: the ground, each obstacle and each crane
     * part, SIM_CONTACT_PER_PAIR points each. */
    int parts = 0;
    for (int c = 0; c < w->def.n_cranes; c++)
        parts += w->def.cranes[c].n_parts;
    w->n_parts_total = parts;
    w->deck_obstacles = 0;
    for (int i = 0; i < w->def.n_obstacles; i++)
        w->deck_obstacles += w->def.obstacles[i].on_deck && w->def.deck.enabled;
    w->cpts_cap = SIM_CONTACT_PER_PAIR * (1 + w->def.n_obstacles + parts);
    w->cpts = malloc(sizeof(sim_contact_pt) * (size_t)w->cpts_cap);
    w->mf_obst =
        calloc((size_t)w->def.n_bodies * (size_t)w->def.n_obstacles + 1, sizeof(sim_mf_cache));
    memset(w->mf_part, 0, sizeof w->mf_part);
    memset(w->mf_body, 0, sizeof w->mf_body);
    w->mf_epoch = 1;
    w->mf_dt = -1;
    for (int i = 0; i < w->def.n_bodies; i++)
        for (int j = 0; j < w->def.n_bodies; j++)
            w->rigged[i][j] = 0;
    for (int r = 0; r < w->def.n_ropes; r++) {
        const rope_def *rd = &w->def.ropes[r];
        if (rd->top.kind == END_BODY && rd->bottom.kind == END_BODY) {
            w->rigged[rd->top.a][rd->bottom.a] = 1;
            w->rigged[rd->bottom.a][rd->top.a] = 1;
        }
    }
    return w->reach.idx && w->cpts && w->mf_obst ? 0 : SIM_ENOMEM;
}

void sim_dyn_deinit(world *w)
{
    for (int b = 0; b < SIM_MAX_BODIES; b++) {
        free(w->cand[b].idx);
        w->cand[b].idx = NULL;
    }
    free(w->reach.idx);
    w->reach.idx = NULL;
    free(w->cpts);
    w->cpts = NULL;
    free(w->mf_obst);
    w->mf_obst = NULL;
}

/* Half extents of a body's world-aligned bounding box: a sphere's radius for a hook, the
 * rotated box's extents for a load (a long beam is not a big sphere). */
static vec3 body_extent(const world *w, int b)
{
    const body_def *bd = &w->def.bodies[b];
    if (bd->kind == BODY_HOOK)
        return v3(bd->half.x, bd->half.x, bd->half.x);
    quat q = w->st.body[b].q;
    vec3 ax = qrot(q, v3(1, 0, 0)), ay = qrot(q, v3(0, 1, 0)), az = qrot(q, v3(0, 0, 1));
    vec3 h = bd->half;
    return v3(fabs(ax.x) * h.x + fabs(ay.x) * h.y + fabs(az.x) * h.z,
              fabs(ax.y) * h.x + fabs(ay.y) * h.y + fabs(az.y) * h.z,
              fabs(ax.z) * h.x + fabs(ay.z) * h.y + fabs(az.z) * h.z);
}

static sim_obb body_obb(const world *w, int b);

/* The crane parts (tracks excepted) whose boxes overlap body b's grown by margin, into
 * w->pcand[b], marking them needed; returns how many. A bounding sphere around the grown
 * box rejects most parts before the separating-axis test. */
static int part_candidates(world *w, int b, double margin)
{
    int n = 0;
    sim_obb bb = body_obb(w, b);
    bb.h = v3add(bb.h, v3(margin, margin, margin));
    bb.r = v3len(bb.h);
    for (int c = 0; c < w->def.n_cranes; c++)
        for (int p = 0; p < w->def.cranes[c].n_parts; p++) {
            const sim_obb *pb = &w->parts.box[c][p];
            if (w->def.cranes[c].parts[p].kind == PART_TRACKS)
                continue;
            /* The grown box's bounding sphere against the part's box (the distance to its
             * nearest point), then the separating axes. */
            vec3 d = v3sub(bb.c, pb->c);
            if (v3dot(d, d) > (pb->r + bb.r) * (pb->r + bb.r))
                continue;
            double h[3] = {pb->h.x, pb->h.y, pb->h.z}, out2 = 0;
            for (int k = 0; k < 3; k++) {
                double e = fabs(v3dot(d, pb->ax[k])) - h[k];
                if (e > 0)
                    out2 += e * e;
            }
            if (out2 > bb.r * bb.r || !sim_contact_overlap(&bb, pb))
                continue;
            w->pcand[b][n++] = c << 8 | p;
            w->part_needed[c][p] = 1;
        }
    w->n_pcand[b] = n;
    return n;
}

void sim_dyn_part_candidates(world *w, double dt)
{
    const scenario *s = &w->def;
    for (int c = 0; c < s->n_cranes; c++)
        for (int p = 0; p < s->cranes[c].n_parts; p++)
            w->part_needed[c][p] = 0;
    /* The margin covers the body's own travel over the step twice and 0.5 m of the parts'
     * (60 m/s at the default step): a function of the state alone, so a restored state picks
     * the same parts. */
    for (int b = 0; b < s->n_bodies; b++) {
        w->n_pcand[b] = 0;
        if (w->n_parts_total > 0)
            part_candidates(w, b, 0.5 + 2.0 * dt * v3len(w->st.body[b].v));
    }
}

/* A strict bound on the wind speed any time of the step can bring (m/s): the mean, the sine
 * gust's two terms, the discrete gust's peak and the turbulence's sines, whose amplitudes sum
 * to at most sqrt(2 N) sigma (Cauchy-Schwarz on a variance of at most sigma^2). */
static double wind_bound(const wind_def *wd)
{
    return fabs(wd->speed_mps) + fabs(wd->gust_amp_mps) + fabs(wd->gust_peak_mps) +
           sqrt(2.0 * WIND_TURB_N) * fabs(wd->turb_sigma_mps);
}

typedef struct {
    const world *w;
    int found;
} deck_query;

static void cand_on_deck(int i, void *ctx)
{
    deck_query *q = ctx;
    q->found |= q->w->def.obstacles[i].on_deck;
}

/* Can body b sleep through a step of dt? See sim_dyn_sleep(). */
/* Body j's half extents, computed once a step for every body's test (ext_ok[j]). */
static vec3 sleep_extent(const world *w, int j, vec3 *ext, unsigned char *ext_ok)
{
    if (!ext_ok[j]) {
        ext[j] = body_extent(w, j);
        ext_ok[j] = 1;
    }
    return ext[j];
}

/* Does sling r between two bodies stay slack through a step of dt, whatever its end `other`
 * (on body os) does at its speeds now? Longer than its span by SLEEP_GAP and twice that
 * end's travel in the step. */
static int slack_stays(const world *w, int r, const body_state *os, const rope_end *other,
                       double dt)
{
    const rope_def *rd = &w->def.ropes[r];
    double travel = 2.0 * dt * (v3len(os->v) + v3len(os->w) * v3len(other->point));
    double l = v3len(v3sub(body_point_world(w, rd->top.a, rd->top.point),
                           body_point_world(w, rd->bottom.a, rd->bottom.point)));
    return rope_length0(w, r) - l > SLEEP_GAP + travel;
}

/* Can body b sleep through a step of dt, as far as it alone goes? See sim_dyn_sleep(): all
 * but its ropes to other bodies, which need[b] marks for the second pass. */
static int can_sleep(world *w, int b, double dt, const unsigned char *still, int any_still,
                     vec3 *ext, unsigned char *ext_ok, unsigned char *need)
{
    const scenario *s = &w->def;
    const body_def *bd = &s->bodies[b];
    const body_state *bs = &w->st.body[b];
    double hl = v3len(bd->half), mg = bd->mass_kg * s->gravity;
    need[b] = 0;
    /* Held by friction, or possibly hung from a crane that holds still (which is what a body
     * in balance without contacts hangs from): the common case of a load in the air under a
     * moving crane is decided here. */
    int held = bs->n_contacts > 0 && bd->friction > 0;
    if (!(mg > 0) || (!held && !any_still))
        return 0;
    /* At rest and in balance: on the ground or on supports, their friction anchors holding it,
     * or hung on ropes that hold still. */
    if (!(v3len(bs->v) <= SLEEP_SPEED && v3len(bs->w) * hl <= SLEEP_SPEED &&
          v3len(bs->f) <= SLEEP_FORCE * mg && v3len(bs->tau) <= SLEEP_FORCE * mg * hl))
        return 0;
    /* No crane part within the step's reach (the candidates' margin covers a part's travel). */
    if (w->n_pcand[b] > 0)
        return 0;
    /* Wind that could move it: the drag of the strongest wind on its largest projected area,
     * against what friction holds; a body that friction does not hold swings in any wind. */
    double u = wind_bound(&w->st.wind);
    double area =
        bd->kind == BODY_HOOK
            ? M_PI * bd->half.x * bd->half.x
            : 4.0 * (bd->half.y * bd->half.z + bd->half.x * bd->half.z + bd->half.x * bd->half.y);
    double drag = 0.5 * w->st.wind.air_density * bd->drag_cd * area * u * u;
    if (held ? drag > SLEEP_FORCE * bd->friction * mg : drag > 0)
        return 0;
    /* Every rope on it stays as it is through the step: off the hook; hung from a crane tip
     * that holds still (its crane's axes at rest and commanded to stay, nothing moving it);
     * or to a body that cannot close the slack within the step (not a crane tip's, whose
     * motion is not known yet), or that sleeps too (the second pass). */
    for (int r = 0; r < s->n_ropes; r++) {
        const rope_def *rd = &s->ropes[r];
        int top = rd->top.kind == END_BODY && rd->top.a == b;
        int bottom = rd->bottom.kind == END_BODY && rd->bottom.a == b;
        if ((!top && !bottom) || w->st.rope[r].off_hook)
            continue;
        const rope_end *other = top ? &rd->bottom : &rd->top;
        if (other->kind == END_TIP) {
            if (!still[other->a])
                return 0;
            continue;
        }
        if (rd->kind == ROPE_HOIST && !(rd->crane >= 0 && still[rd->crane]))
            return 0;
        const body_state *os = &w->st.body[other->a];
        if (!slack_stays(w, r, os, other, dt))
            need[b] = 1; /* taut, or may go taut: only if that body sleeps too */
    }
    /* No other body (but those slung to it, which never push it) can come within SLEEP_GAP:
     * their boxes, grown by twice their travel in the step (a turn moves a point by at most
     * the angle times its distance from the centre), against its own. */
    vec3 eb = sleep_extent(w, b, ext, ext_ok);
    for (int j = 0; j < s->n_bodies; j++) {
        if (j == b || w->rigged[b][j])
            continue;
        const body_state *js = &w->st.body[j];
        double travel =
            SLEEP_GAP + 2.0 * dt * (v3len(js->v) + v3len(js->w) * v3len(s->bodies[j].half));
        vec3 e = v3add(v3add(eb, sleep_extent(w, j, ext, ext_ok)), v3(travel, travel, travel));
        vec3 d = v3sub(js->x, bs->x);
        if (!(fabs(d.x) > e.x || fabs(d.y) > e.y || fabs(d.z) > e.z))
            return 0;
    }
    /* Nothing of a moving vessel near: its deck would carry the support away. */
    if (w->deck_obstacles > 0) {
        deck_query q = {w, 0};
        vec3 e = v3add(eb, v3(0.5, 0.5, 0.5));
        sim_grid_query(&w->grid, v3sub(bs->x, e), v3add(bs->x, e), cand_on_deck, &q);
        if (q.found)
            return 0;
    }
    return 1;
}

/* The second pass of sim_dyn_sleep(): body b, which passed can_sleep(), keeps its rope to
 * another body only if that body cannot pull it (the slack stays) or sleeps too. */
static int ropes_rest(const world *w, int b, double dt, const unsigned char *asleep)
{
    const scenario *s = &w->def;
    for (int r = 0; r < s->n_ropes; r++) {
        const rope_def *rd = &s->ropes[r];
        if (rd->top.kind != END_BODY || rd->bottom.kind != END_BODY || w->st.rope[r].off_hook)
            continue;
        int o = rd->top.a == b ? rd->bottom.a : rd->bottom.a == b ? rd->top.a : -1;
        if (o < 0 || asleep[o])
            continue;
        const rope_end *other = rd->top.a == b ? &rd->bottom : &rd->top;
        if (!slack_stays(w, r, &w->st.body[o], other, dt))
            return 0;
    }
    return 1;
}

int sim_dyn_sleep(world *w, double dt, const unsigned char *still)
{
    int n = 0, nb = w->def.n_bodies;
    vec3 ext[SIM_MAX_BODIES];
    unsigned char ext_ok[SIM_MAX_BODIES] = {0}, need[SIM_MAX_BODIES];
    int any_still = 0;
    for (int c = 0; c < w->def.n_cranes; c++)
        any_still |= still[c];
    for (int b = 0; b < nb; b++)
        w->asleep[b] = (unsigned char)can_sleep(w, b, dt, still, any_still, ext, ext_ok, need);
    /* A hook and the load on its taut slings sleep together or not at all: wake, until none
     * changes, each whose rope to a body that is awake could pull it (a fixed point, in
     * index order, so a function of the state). */
    for (int changed = 1; changed;) {
        changed = 0;
        for (int b = 0; b < nb; b++)
            if (w->asleep[b] && need[b] && !ropes_rest(w, b, dt, w->asleep)) {
                w->asleep[b] = 0;
                changed = 1;
            }
    }
    for (int b = 0; b < nb; b++) {
        if (w->asleep[b]) {
            /* A sleeping body is at rest (it was moving slower than SLEEP_SPEED). */
            w->st.body[b].v = v3(0, 0, 0);
            w->st.body[b].w = v3(0, 0, 0);
        }
        n += w->asleep[b];
    }
    return n;
}

static void body_candidates(world *w, int b, double margin, sim_cand_list *cl)
{
    const body_state *bs = &w->st.body[b];
    vec3 e = v3add(body_extent(w, b), v3(margin, margin, margin));
    cl->n = 0;
    sim_grid_query(&w->grid, v3sub(bs->x, e), v3add(bs->x, e), cand_add, cl);
    /* In the obstacles' order, as a scan of 16 or fewer reports them, so the contact points,
     * and the sums of their forces, come in the same order whatever the grid's cells. */
    for (int i = 1; i < cl->n; i++) {
        int v = cl->idx[i], j = i;
        for (; j > 0 && cl->idx[j - 1] > v; j--)
            cl->idx[j] = cl->idx[j - 1];
        cl->idx[j] = v;
    }
}

void sim_dyn_candidates(world *w, double dt)
{
    /* Once a step, with a margin of 0.5 m beyond the body's travel and turn over the step
     * (twice, as for the parts): the substeps' contacts test every obstacle listed, and one
     * that is not touching adds no point, so the list only has to hold every one that can. */
    for (int b = 0; b < w->def.n_bodies; b++) {
        const body_state *bs = &w->st.body[b];
        if (w->asleep[b]) {
            w->cand[b].n = 0;
            continue;
        }
        double reach = v3len(bs->v) + v3len(bs->w) * v3len(w->def.bodies[b].half);
        body_candidates(w, b, 0.5 + 2.0 * dt * reach, &w->cand[b]);
    }
}

/* An anchor on a part of the vessel is kept in the vessel's own frame (where the point is
 * with the deck level), so it rides the deck between evaluations; others in the world's. */
static int anchor_on_deck(const world *w, int code, const sim_deck_motion *dm)
{
    return dm && ((code >> 24) & 0xff) == SIM_P_OBST && w->def.obstacles[code & 0xffff].on_deck;
}

static vec3 anchor_to_world(const world *w, int code, vec3 a, const sim_deck_motion *dm)
{
    return anchor_on_deck(w, code, dm) ? xapply(&dm->x, a) : a;
}

static vec3 anchor_from_world(const world *w, int code, vec3 p, const sim_deck_motion *dm)
{
    if (!anchor_on_deck(w, code, dm))
        return p;
    const double *r = dm->x.r;
    vec3 d = v3sub(p, dm->x.p);
    return v3(r[0] * d.x + r[3] * d.y + r[6] * d.z, r[1] * d.x + r[4] * d.y + r[7] * d.z,
              r[2] * d.x + r[5] * d.y + r[8] * d.z);
}

static sim_obb body_obb(const world *w, int b)
{
    return sim_collision_body_box(&w->def.bodies[b], w->st.body[b].x, w->st.body[b].q);
}

/* The manifold of body b (box bb) against box ob: a hook is a sphere. */
static int manifold_vs_box(const world *w, int b, const sim_obb *bb, const sim_obb *ob,
                           sim_manifold *m)
{
    if (w->def.bodies[b].kind == BODY_HOOK)
        return sim_contact_sphere_box(bb->c, w->def.bodies[b].half.x, ob, m);
    return sim_contact_box_box(bb, ob, m);
}

static void push_points(world *w, int *n, const sim_manifold *m, vec3 vo, vec3 omega, vec3 o,
                        double mu, int code, int anchor)
{
    for (int i = 0; i < m->np && *n < w->cpts_cap; i++) {
        sim_contact_pt *cp = &w->cpts[(*n)++];
        cp->p = m->p[i];
        cp->n = m->n;
        cp->depth = m->depth[i];
        cp->vo = v3add(vo, v3cross(omega, v3sub(m->p[i], o)));
        cp->mu = mu;
        cp->code = code;
        cp->anchor = anchor;
    }
}

void sim_dyn_begin_step(world *w, double dt)
{
    w->mf_epoch++;
    w->mf_dt = dt;
}

/* A bound on how fast a point of box a (centre velocity va, angular velocity wa) moves
 * against the point of box b where it is (vb, wb), within both boxes' spheres (m/s): two
 * members carried side by side move little against each other. */
static double pair_speed(vec3 va, vec3 wa, const sim_obb *a, vec3 vb, vec3 wb, const sim_obb *b)
{
    return v3len(v3sub(va, vb)) + v3len(wa) * a->r + v3len(wb) * b->r;
}

/* The kept face contact c of boxes a and b at their poses now: each incident point where its
 * box has carried it, its depth under the reference face, and the midpoint, as face_contact()
 * of contact.c puts it. */
static int mf_replay(const sim_mf_cache *c, const sim_obb *a, const sim_obb *b, sim_manifold *m)
{
    const sim_obb *R = c->ref_is_a ? a : b, *I = c->ref_is_a ? b : a;
    vec3 nref = v3scale(R->ax[c->k], c->s);
    double hk = c->k == 0 ? R->h.x : c->k == 1 ? R->h.y : R->h.z;
    vec3 rc = v3madd(R->c, nref, hk);
    m->n = c->ref_is_a ? v3scale(nref, -1) : nref;
    m->ref = c->ref_is_a ? 1 : 2;
    m->ref_axis = c->k;
    m->np = 0;
    for (int i = 0; i < c->np; i++) {
        vec3 l = c->l[i];
        vec3 aw = v3madd(v3madd(v3madd(I->c, I->ax[0], l.x), I->ax[1], l.y), I->ax[2], l.z);
        double depth = -v3dot(v3sub(aw, rc), nref);
        if (depth <= 0)
            continue;
        m->p[m->np] = v3madd(aw, nref, 0.5 * depth);
        m->depth[m->np] = depth;
        m->np++;
    }
    return m->np;
}

/* sim_contact_box_box() of a and b, or within a step the contact it found at the first
 * evaluation (c). A touching pair is kept when the boxes' relative travel over the step,
 * speed times dt, stays under MF_SLIDE (speed is that bound, m/s): the kept points are
 * material points of the incident box, so their depths are exact; only where the polygon was
 * clipped at the reference face's sides, and a corner that would come into touch, can be off,
 * by at most that travel, and only until the next step finds the contact afresh. Made anew
 * each step from the step's own evaluations, so a restored state steps as the original did. */
int sim_dyn_box_box(world *w, sim_mf_cache *c, const sim_obb *a, const sim_obb *b, double speed,
                    sim_manifold *m)
{
    if (c->epoch == w->mf_epoch)
        return c->ref_is_a < 0 ? sim_contact_box_box_edge(a, c->k / 3, b, c->k % 3, m)
                               : mf_replay(c, a, b, m);
    int np = sim_contact_box_box(a, b, m);
    if (np == 0 || m->ref == 0 || !(w->mf_dt >= 0) || !(speed * w->mf_dt <= MF_SLIDE))
        return np;
    if (m->ref == 3) { /* an edge pair: only its axis is kept */
        c->ref_is_a = -1;
        c->k = m->ref_axis;
        c->epoch = w->mf_epoch;
        return np;
    }
    const sim_obb *R = m->ref == 1 ? a : b, *I = m->ref == 1 ? b : a;
    vec3 nref = m->ref == 1 ? v3scale(m->n, -1) : m->n;
    c->ref_is_a = m->ref == 1;
    c->k = m->ref_axis;
    c->s = v3dot(nref, R->ax[c->k]) > 0 ? 1.0 : -1.0;
    c->np = np;
    for (int i = 0; i < np; i++) {
        vec3 d = v3sub(v3madd(m->p[i], nref, -0.5 * m->depth[i]), I->c);
        c->l[i] = v3(v3dot(d, I->ax[0]), v3dot(d, I->ax[1]), v3dot(d, I->ax[2]));
    }
    c->epoch = w->mf_epoch;
    return np;
}

/* Every point where body b touches the ground, an obstacle or a crane part, into w->cpts;
 * the parts of the vessel where the deck motion dm puts them, moving with it. */
static int gather_contacts(world *w, int b, const sim_obb *bbp, const sim_cand_list *cl,
                           const sim_deck_motion *dm)
{
    const body_def *bd = &w->def.bodies[b];
    const body_state *bs = &w->st.body[b];
    sim_obb bb = *bbp;
    sim_manifold m;
    int n = 0;
    vec3 zero = v3(0, 0, 0);
    if (bd->kind == BODY_HOOK) {
        double depth = w->def.ground_z - (bs->x.z - bd->half.x);
        if (depth > 0) {
            m.n = v3(0, 0, 1);
            m.np = 1;
            m.p[0] = v3(bs->x.x, bs->x.y, w->def.ground_z);
            m.depth[0] = depth;
            push_points(w, &n, &m, zero, zero, zero, fmin(bd->friction, w->def.ground_friction),
                        SIM_PCODE(SIM_P_GROUND, 0, 0), 1);
        }
    } else if (sim_contact_box_ground(&bb, w->def.ground_z, &m) > 0) {
        push_points(w, &n, &m, zero, zero, zero, fmin(bd->friction, w->def.ground_friction),
                    SIM_PCODE(SIM_P_GROUND, 0, 0), 1);
    }
    /* A load's contacts with boxes that do not move with the deck may be kept (sim_dyn_box_box()).
     */
    vec3 zero3 = v3(0, 0, 0);
    double speed = bd->kind == BODY_LOAD ? pair_speed(bs->v, bs->w, &bb, zero3, zero3, &bb) : 0;
    for (int c = 0; c < cl->n; c++) {
        int oi = cl->idx[c];
        int deck = w->def.obstacles[oi].on_deck && dm;
        sim_obb ob = sim_collision_obstacle_box_at(w, oi, dm);
        sim_mf_cache *kept = &w->mf_obst[b * w->def.n_obstacles + oi];
        int got = bd->kind == BODY_LOAD && !w->def.obstacles[oi].on_deck
                      ? sim_dyn_box_box(w, kept, &bb, &ob, speed, &m)
                      : manifold_vs_box(w, b, &bb, &ob, &m);
        if (got > 0)
            push_points(w, &n, &m, deck ? dm->v : zero, deck ? dm->w : zero, deck ? dm->o : zero,
                        bd->friction, SIM_PCODE(SIM_P_OBST, 0, oi),
                        w->def.obstacles[oi].kind == OBST_SUPPORT);
    }
    /* Crane parts push back too (a load swung into the crane's own tower is stopped); their
     * surface moves with the crane, so no sticking anchor. Tracks lie on the ground. */
    for (int i = 0; i < w->n_pcand[b]; i++) {
        int c = w->pcand[b][i] >> 8, p = w->pcand[b][i] & 0xff;
        const sim_obb *pb = &w->parts.box[c][p];
        int got;
        if (bd->kind == BODY_LOAD) {
            double sp = pair_speed(bs->v, bs->w, &bb, w->parts.v[c][p], w->parts.w[c][p], pb);
            got = sim_dyn_box_box(w, &w->mf_part[b][i], &bb, pb, sp, &m);
        } else {
            got = manifold_vs_box(w, b, &bb, pb, &m);
        }
        if (got > 0)
            push_points(w, &n, &m, w->parts.v[c][p], w->parts.w[c][p], pb->c, bd->friction,
                        SIM_PCODE(SIM_P_PART, c, p), 0);
    }
    return n;
}

/* The bodies' boxes of one force evaluation, each made when first asked for. */
typedef struct {
    sim_obb box[SIM_MAX_BODIES];
    unsigned char ok[SIM_MAX_BODIES];
} eval_boxes;

static const sim_obb *eval_box(const world *w, eval_boxes *eb, int b)
{
    if (!eb->ok[b]) {
        eb->box[b] = body_obb(w, b);
        eb->ok[b] = 1;
    }
    return &eb->box[b];
}

/* Penalty force of one contact point on a body of mass m (stiffness kn, damping cn), with
 * its friction: held by a sticking anchor (slot *a of the body, or none when a < 0) or, on a
 * moving surface, viscous up to the Coulomb cap. Returns the force; fn gets its normal part. */
static vec3 contact_force(world *w, int b, const sim_contact_pt *cp, double kn, double cn,
                          body_state *nb, int slot, double *fn_out)
{
    body_state *bs = &w->st.body[b];
    vec3 r = v3sub(cp->p, bs->x);
    vec3 vp = v3add(bs->v, v3cross(bs->w, r));
    vec3 vrel = v3sub(vp, cp->vo);
    double vn = v3dot(vrel, cp->n);
    double fn = kn * cp->depth - cn * vn;
    if (fn < 0)
        fn = 0;
    *fn_out = fn;
    vec3 vt = v3madd(vrel, cp->n, -vn);
    vec3 ft;
    double cap = cp->mu * fn;
    if (slot >= 0) {
        /* Sticking friction: a tangential spring from the body's material point to where it
         * first touched the support, capped by mu N; past the cap the anchor slides along. */
        vec3 mat = body_point_world(w, b, nb->anchor_body[slot]);
        vec3 anchor = nb->anchor[slot];
        vec3 disp = v3sub(mat, anchor);
        disp = v3madd(disp, cp->n, -v3dot(disp, cp->n));
        ft = v3sub(v3scale(disp, -kn), v3scale(vt, cn));
        double ftl = v3len(ft);
        if (ftl > cap && ftl > 0) {
            ft = v3scale(ft, cap / ftl);
            disp = v3scale(ft, -1.0 / kn);
        }
        /* The anchor follows the contact point: the material point is re-taken at the
         * contact, keeping the spring's stretch, so a beam sliding over a pier's corner
         * stays held at that corner. */
        nb->anchor_body[slot] = qrotinv(bs->q, v3sub(cp->p, bs->x));
        nb->anchor[slot] = v3sub(cp->p, disp);
    } else {
        ft = v3scale(vt, -cn);
        double ftl = v3len(ft);
        if (ftl > cap && ftl > 0)
            ft = v3scale(ft, cap / ftl);
    }
    return v3add(v3scale(cp->n, fn), ft);
}

/* The slot of the old anchors that holds this point: same support, within 5 cm. */
static int anchor_match(const world *w, const body_state *bs, const sim_contact_pt *cp,
                        const unsigned char *taken, const sim_deck_motion *dm)
{
    for (int i = 0; i < bs->n_contacts; i++) {
        if (taken[i] || bs->anchor_code[i] != cp->code)
            continue;
        vec3 d = v3sub(anchor_to_world(w, cp->code, bs->anchor[i], dm), cp->p);
        if (v3dot(d, d) < 0.05 * 0.05)
            return i;
    }
    return -1;
}

/* Keeps the first n anchors of a body and zeroes the slots after them that were in use, so
 * unused slots are always zero (the state is hashed byte by byte). */
static void clear_anchors(body_state *bs, int n)
{
    for (int i = n; i < bs->n_contacts; i++) {
        bs->anchor_code[i] = 0;
        bs->anchor[i] = v3(0, 0, 0);
        bs->anchor_body[i] = v3(0, 0, 0);
    }
    bs->n_contacts = n;
}

static void add_contacts(world *w, int b, eval_boxes *box, const sim_cand_list *cl, forces *F,
                         int commit, const sim_deck_motion *dm)
{
    const body_def *bd = &w->def.bodies[b];
    body_state *bs = &w->st.body[b];
    /* Nothing near, well clear of the ground and of every crane part (the common case of a
     * load in the air): no point can touch. */
    if (cl->n == 0 && w->n_pcand[b] == 0 && bs->x.z - body_extent(w, b).z > w->def.ground_z) {
        if (commit) {
            clear_anchors(bs, 0);
            bs->support_n = 0;
        }
        return;
    }
    int np = gather_contacts(w, b, eval_box(w, box, b), cl, dm);
    if (np == 0) {
        if (commit) {
            clear_anchors(bs, 0);
            bs->support_n = 0;
        }
        return;
    }
    double m = bd->mass_kg;
    /* The body's contact stiffness is shared among its points (a load usually stands on four,
     * a hook on one), so a beam on two piers sinks as far as a box on the ground. */
    double share = bd->kind == BODY_LOAD ? 4.0 : 1.0;
    if (np > share)
        share = np;
    double kn = m * CONTACT_OMEGA * CONTACT_OMEGA / share;
    double cn = 2.0 * CONTACT_ZETA * sqrt(kn * m / share);
    double support = 0;
    /* The anchors of this evaluation: matched to the old ones by support and place, new ones
     * where a point first touches; only a commit keeps them. */
    body_state nb;
    nb.n_contacts = 0;
    unsigned char taken[SIM_MAX_CONTACTS] = {0};
    for (int i = 0; i < np; i++) {
        const sim_contact_pt *cp = &w->cpts[i];
        int slot = -1;
        if (cp->anchor && nb.n_contacts < SIM_MAX_CONTACTS) {
            slot = nb.n_contacts++;
            int old = anchor_match(w, bs, cp, taken, dm);
            nb.anchor_code[slot] = cp->code;
            if (old >= 0) {
                taken[old] = 1;
                nb.anchor[slot] = anchor_to_world(w, cp->code, bs->anchor[old], dm);
                nb.anchor_body[slot] = bs->anchor_body[old];
            } else {
                nb.anchor[slot] = cp->p;
                nb.anchor_body[slot] = qrotinv(bs->q, v3sub(cp->p, bs->x));
            }
        }
        double fn;
        vec3 f = contact_force(w, b, cp, kn, cn, &nb, slot, &fn);
        F->f[b] = v3add(F->f[b], f);
        F->tau[b] = v3add(F->tau[b], v3cross(v3sub(cp->p, bs->x), f));
        support += fn * cp->n.z;
    }
    if (commit) {
        memcpy(bs->anchor_code, nb.anchor_code, sizeof(int) * (size_t)nb.n_contacts);
        for (int i = 0; i < nb.n_contacts; i++)
            bs->anchor[i] = anchor_from_world(w, nb.anchor_code[i], nb.anchor[i], dm);
        memcpy(bs->anchor_body, nb.anchor_body, sizeof(vec3) * (size_t)nb.n_contacts);
        clear_anchors(bs, nb.n_contacts);
        bs->support_n = support;
    }
}

/* Bodies against each other (loads, and a hook against a load it does not carry): one
 * manifold per pair, equal and opposite forces with the pair's reduced mass, viscous
 * friction up to the Coulomb cap. Support from a load below counts in support_n. */
static void add_body_contacts(world *w, eval_boxes *box, forces *F, int commit)
{
    const scenario *s = &w->def;
    for (int i = 0; i < s->n_bodies; i++)
        for (int j = i + 1; j < s->n_bodies; j++) {
            /* A sleeping body has no other within SLEEP_GAP of it (sim_dyn_sleep()). */
            if (w->rigged[i][j] || w->asleep[i] || w->asleep[j])
                continue;
            const body_def *di = &s->bodies[i], *dj = &s->bodies[j];
            if (di->kind == BODY_HOOK && dj->kind == BODY_HOOK)
                continue;
            body_state *si = &w->st.body[i], *sj = &w->st.body[j];
            const sim_obb bi = *eval_box(w, box, i), bj = *eval_box(w, box, j);
            vec3 d = v3sub(bi.c, bj.c);
            if (v3dot(d, d) > (bi.r + bj.r) * (bi.r + bj.r))
                continue;
            sim_manifold m;
            int np;
            if (di->kind == BODY_HOOK)
                np = sim_contact_sphere_box(bi.c, di->half.x, &bj, &m);
            else if (dj->kind == BODY_HOOK) {
                np = sim_contact_sphere_box(bj.c, dj->half.x, &bi, &m);
                m.n = v3scale(m.n, -1);
            } else
                np = sim_dyn_box_box(w, &w->mf_body[i][j], &bi, &bj,
                                     pair_speed(si->v, si->w, &bi, sj->v, sj->w, &bj), &m);
            if (np == 0)
                continue;
            double mi = di->mass_kg, mj = dj->mass_kg;
            double mr = mi * mj / (mi + mj);
            double share = np > 4 ? np : 4;
            double kn = mr * CONTACT_OMEGA * CONTACT_OMEGA / share;
            double cn = 2.0 * CONTACT_ZETA * sqrt(kn * mr / share);
            double mu = fmin(di->friction, dj->friction);
            for (int k = 0; k < np; k++) {
                vec3 p = m.p[k];
                vec3 vi = v3add(si->v, v3cross(si->w, v3sub(p, si->x)));
                vec3 vj = v3add(sj->v, v3cross(sj->w, v3sub(p, sj->x)));
                vec3 vrel = v3sub(vi, vj);
                double vn = v3dot(vrel, m.n);
                double fn = kn * m.depth[k] - cn * vn;
                if (fn < 0)
                    fn = 0;
                vec3 ft = v3scale(v3madd(vrel, m.n, -vn), -cn);
                double ftl = v3len(ft), cap = mu * fn;
                if (ftl > cap && ftl > 0)
                    ft = v3scale(ft, cap / ftl);
                vec3 f = v3add(v3scale(m.n, fn), ft); /* on i */
                F->f[i] = v3add(F->f[i], f);
                F->tau[i] = v3add(F->tau[i], v3cross(v3sub(p, si->x), f));
                F->f[j] = v3sub(F->f[j], f);
                F->tau[j] = v3sub(F->tau[j], v3cross(v3sub(p, sj->x), f));
                if (commit && m.n.z > 0)
                    si->support_n += fn * m.n.z;
                else if (commit && m.n.z < 0)
                    sj->support_n -= fn * m.n.z;
            }
        }
}

/* The sway damping force -c v of coefficients c[0] along the horizontal e1, c[1] across it,
 * and their mean on the vertical (the small part of a swing across a rope that is not
 * horizontal). */
static vec3 sway_force(vec3 v, vec3 e1, const double *c)
{
    if (c[0] == c[1]) /* point masses: the same both ways */
        return v3scale(v, -c[0]);
    vec3 e2 = v3(-e1.y, e1.x, 0);
    double v1 = v3dot(v, e1), v2 = v3dot(v, e2);
    return v3(-(c[0] * v1 * e1.x + c[1] * v2 * e2.x), -(c[0] * v1 * e1.y + c[1] * v2 * e2.y),
              -0.5 * (c[0] + c[1]) * v.z);
}

/* Sway damping of the loads on bridles (see sim_dyn_sway()): across the line from the legs'
 * meeting point to the centre of mass, on the velocity of one relative to the other, and on
 * the load's swing rate relative to its suspension's, times its inertia about the two
 * horizontal axes. */
typedef struct {
    vec3 p[SIM_MAX_BODIES], v[SIM_MAX_BODIES]; /* sums of the taut legs' top points, velocities */
    int n[SIM_MAX_BODIES];
} bridle_tops;

static void add_bridle_sway(world *w, const sim_kin *k, const bridle_tops *bt, forces *F)
{
    const scenario *s = &w->def;
    for (int b = 0; b < s->n_bodies; b++) {
        if (w->sway_bridle_top[b] < -1 || bt->n[b] == 0)
            continue;
        const body_state *bs = &w->st.body[b];
        int t = w->sway_bridle_top[b];
        /* a bridle from a crane tip: its legs share it */
        vec3 wtop = v3(0, 0, 0);
        if (t == -1 && w->sway_crane[b] >= 0)
            wtop = k->tipw[w->sway_crane[b]][w->sway_tip[b]];
        vec3 meet = v3scale(bt->p[b], 1.0 / bt->n[b]), vmeet = v3scale(bt->v[b], 1.0 / bt->n[b]);
        vec3 rel = v3sub(bs->x, meet);
        /* As for a rope from a tip, the swing is measured in the frame of the member that
         * carries the bridle, so steady slewing is not damped. */
        vec3 dv = v3sub(v3sub(bs->v, vmeet), v3cross(wtop, rel));
        vec3 u = v3norm(rel);
        vec3 f = sway_force(v3madd(dv, u, -v3dot(dv, u)), w->sway_e1[b], w->sway_bridle[b]);
        F->f[b] = v3add(F->f[b], f);
        if (t >= 0) {
            F->f[t] = v3sub(F->f[t], f);
            F->tau[t] = v3sub(F->tau[t], v3cross(v3sub(meet, w->st.body[t].x), f));
        }
        /* a0 I on the swing rate, about the two horizontal axes (sim_dyn_sway()) */
        const double *m = w->sway_rot[b];
        vec3 wref = w->sway_crane[b] >= 0 ? k->tipw[w->sway_crane[b]][w->sway_tip[b]] : wtop;
        vec3 dw = v3sub(bs->w, wref);
        F->tau[b].x -= m[0] * dw.x + m[1] * dw.y;
        F->tau[b].y -= m[2] * dw.x + m[3] * dw.y;
    }
}

/* The forces at the current positions; the contacts use the candidate lists w->cand. */
static void eval_forces(world *w, const sim_kin *k, double t, forces *F, int commit)
{
    const scenario *s = &w->def;
    memset(F, 0, sizeof *F);
    /* The deck's motion, when a body has a part of the vessel among its candidates. */
    sim_deck_motion dm;
    int deck_near = 0;
    for (int b = 0; b < s->n_bodies && w->deck_obstacles && !deck_near; b++)
        for (int c = 0; c < w->cand[b].n && !deck_near; c++)
            deck_near = s->obstacles[w->cand[b].idx[c]].on_deck;
    if (deck_near)
        sim_kin_deck_motion(s, t, &dm);
    vec3 wind = wind_at(&w->st.wind, NULL, t);
    if (w->st.wind.turb_sigma_mps > 0) {
        double u = sim_dyn_turbulence(w, t);
        wind.x += u * cos(w->st.wind.direction_rad);
        wind.y += u * sin(w->st.wind.direction_rad);
    }
    /* The bodies' boxes, made once an evaluation when first needed, for the contacts with the
     * ground, the obstacles, the crane parts and each other (no body moves within it). */
    eval_boxes box;
    memset(box.ok, 0, sizeof box.ok);
    for (int b = 0; b < s->n_bodies; b++) {
        const body_def *bd = &s->bodies[b];
        const body_state *bs = &w->st.body[b];
        if (w->asleep[b]) /* it keeps its forces, its anchors and its support */
            continue;
        F->f[b].z -= bd->mass_kg * s->gravity;
        /* Drag 0.5 rho Cd A |u| u on the projected area across the relative wind. */
        vec3 u = v3sub(wind, bs->v);
        double ul = v3len(u);
        if (ul > 1e-9 && w->st.wind.air_density > 0) {
            double area;
            if (bd->kind == BODY_HOOK) {
                area = M_PI * bd->half.x * bd->half.x;
            } else {
                vec3 dl = qrotinv(bs->q, v3scale(u, 1.0 / ul));
                area = 4.0 * (fabs(dl.x) * bd->half.y * bd->half.z +
                              fabs(dl.y) * bd->half.x * bd->half.z +
                              fabs(dl.z) * bd->half.x * bd->half.y);
            }
            F->f[b] = v3madd(F->f[b], u, 0.5 * w->st.wind.air_density * bd->drag_cd * area * ul);
        }
        /* Sway damping, mass part: on the velocity relative to the suspension, moving with
         * the crane member that carries it, across the line to it (see sim_dyn_sway()). */
        if (w->sway_body[b][0] > 0) {
            int c = w->sway_crane[b], tp = w->sway_tip[b];
            vec3 rel = v3sub(bs->x, k->tip[c][tp]);
            vec3 vref = v3add(k->tipv[c][tp], v3cross(k->tipw[c][tp], rel));
            vec3 dv = v3sub(bs->v, vref);
            vec3 ur = v3norm(rel);
            dv = v3madd(dv, ur, -v3dot(dv, ur));
            F->f[b] = v3add(F->f[b], sway_force(dv, w->sway_e1[b], w->sway_body[b]));
        }
        /* The rotator's drive turns the hook's lower part towards the axis value, a stiff
         * servo whose torque is capped at the drive's limit. */
        if (bd->kind == BODY_HOOK && turns(w, b)) {
            const crane_state *cs = &w->st.crane[bd->crane];
            double Iz = w->inertia[b].z;
            double e = cs->q[bd->rotator_axis] - qheading(bs->q);
            e -= 2.0 * M_PI * floor((e + M_PI) / (2.0 * M_PI));
            double tq = Iz * ROTATOR_OMEGA * ROTATOR_OMEGA * e +
                        2.0 * Iz * ROTATOR_OMEGA * (cs->qd[bd->rotator_axis] - bs->w.z);
            double lim = bd->rotator_torque_nm > 0 ? bd->rotator_torque_nm : ROTATOR_TORQUE_DEFAULT;
            F->tau[b].z += sim_clamp(tq, -lim, lim);
        }
        add_contacts(w, b, &box, &w->cand[b], F, commit, deck_near ? &dm : NULL);
    }
    add_body_contacts(w, &box, F, commit);
    bridle_tops tops;
    if (w->n_bridles > 0)
        for (int b = 0; b < s->n_bodies; b++) {
            tops.p[b] = tops.v[b] = v3(0, 0, 0);
            tops.n[b] = 0;
        }
    for (int r = 0; r < s->n_ropes; r++) {
        /* A rigged sling off the hook carries nothing (world.c hooks it on and off); its
         * length is measured once, at the end of the step (sim_dyn_slack_lengths()). */
        if (w->st.rope[r].off_hook)
            continue;
        const rope_def *rd = &s->ropes[r];
        vec3 pt = sim_dyn_rope_end_pos(w, k, &rd->top);
        vec3 pb = sim_dyn_rope_end_pos(w, k, &rd->bottom);
        vec3 d = v3sub(pt, pb);
        double l = v3len(d);
        double l0 = rope_length0(w, r);
        double T = 0;
        if (l > l0 && l > 1e-9) {
            vec3 u = v3scale(d, 1.0 / l);
            vec3 vt = rope_end_vel(w, k, &rd->top, pt);
            vec3 vb = rope_end_vel(w, k, &rd->bottom, pb);
            vec3 vrel = v3sub(vt, vb);
            double ldot = v3dot(vrel, u);
            if (w->sway_leg[r]) { /* its top, for the bridle's damper (add_bridle_sway()) */
                tops.p[rd->bottom.a] = v3add(tops.p[rd->bottom.a], pt);
                tops.v[rd->bottom.a] = v3add(tops.v[rd->bottom.a], vt);
                tops.n[rd->bottom.a]++;
            }
            double keff = sim_dyn_rope_keff(w, r);
            double mt = end_mass(w, &rd->top), mb = end_mass(w, &rd->bottom);
            double mred = isinf(mt) ? mb : (mt * mb) / (mt + mb);
            /* Damping as a ratio of critical (seed 003 eq. 20) or, where the data gives it,
             * as a coefficient per line (seed 002: d = 4000 N s/m). Falls act in parallel. */
            double c = rd->damping_ns_per_m > 0
                           ? rd->damping_ns_per_m * (double)(rd->falls > 0 ? rd->falls : 1)
                           : rd->damping_ratio * 2.0 * sqrt(keff * mred);
            T = keff * (l - l0) + c * ldot;
            if (T < 0)
                T = 0;
            vec3 f = v3scale(u, T);
            /* Sway damping, stiffness part: across the rope, on the relative velocity of its
             * ends. As in seed 000 the swing is measured in the frame of the crane member that
             * carries the rope (the slewing jib), so steady slewing is not damped. */
            if (w->sway_rope[r][0] > 0) {
                vec3 vswing = vrel;
                if (rd->top.kind == END_TIP)
                    vswing = v3add(vswing, v3cross(k->tipw[rd->top.a][rd->top.b], v3sub(pb, pt)));
                vec3 vperp = v3madd(vswing, u, -v3dot(vswing, u));
                f = v3sub(f, sway_force(vperp, w->sway_e1[rd->bottom.a], w->sway_rope[r]));
            }
            if (rd->bottom.kind == END_BODY) {
                int bb = rd->bottom.a;
                F->f[bb] = v3add(F->f[bb], f);
                F->tau[bb] = v3add(F->tau[bb], v3cross(v3sub(pb, w->st.body[bb].x), f));
            }
            if (rd->top.kind == END_BODY) {
                int bt = rd->top.a;
                F->f[bt] = v3sub(F->f[bt], f);
                F->tau[bt] = v3sub(F->tau[bt], v3cross(v3sub(pt, w->st.body[bt].x), f));
            }
        }
        if (commit) {
            rope_state *rs = &w->st.rope[r];
            rs->tension_n = T;
            rs->length_m = l;
            rs->slack = T <= 0;
        }
    }
    if (w->n_bridles > 0)
        add_bridle_sway(w, k, &tops, F);
}

void sim_dyn_slack_lengths(world *w, const sim_kin *k)
{
    for (int r = 0; r < w->def.n_ropes; r++) {
        if (!w->st.rope[r].off_hook)
            continue;
        const rope_def *rd = &w->def.ropes[r];
        rope_state *rs = &w->st.rope[r];
        vec3 d =
            v3sub(sim_dyn_rope_end_pos(w, k, &rd->top), sim_dyn_rope_end_pos(w, k, &rd->bottom));
        rs->tension_n = 0;
        rs->length_m = v3len(d);
        rs->slack = 1;
    }
}

void sim_dyn_substep(world *w, const sim_kin *k0, const sim_kin *k1, double h)
{
    const scenario *s = &w->def;
    /* First same as last: the forces at the end of the previous substep are the forces
     * at the start of this one (positions and tips are the same; only velocity-dependent
     * terms lag by half a substep). They live in the state, so a restored state replays
     * bit for bit. */
    forces F;
    if (w->st.forces_valid) {
        for (int b = 0; b < s->n_bodies; b++) {
            F.f[b] = w->st.body[b].f;
            F.tau[b] = w->st.body[b].tau;
        }
    } else {
        eval_forces(w, k0, w->st.t, &F, 0);
    }
    vec3 Lh[SIM_MAX_BODIES];
    for (int b = 0; b < s->n_bodies; b++) {
        body_state *bs = &w->st.body[b];
        if (w->asleep[b])
            continue;
        double im = w->inv_mass[b];
        bs->v = v3madd(bs->v, F.f[b], 0.5 * h * im);
        bs->x = v3madd(bs->x, bs->v, h);
        if (is_load(w, b)) {
            Lh[b] = v3madd(inertia_apply(w, b, bs->w), F.tau[b], 0.5 * h);
            bs->w = inv_inertia_apply(w, b, Lh[b]);
            double wl = v3len(bs->w);
            if (wl > 1e-15)
                bs->q = qnorm(qmul(qaxis(bs->w, wl * h), bs->q));
        } else if (turns(w, b)) {
            /* A hook with a rotator turns about z alone: the hoist reeving holds its tilt. */
            bs->w = v3(0, 0, bs->w.z + 0.5 * h * F.tau[b].z / w->inertia[b].z);
            if (bs->w.z != 0)
                bs->q = qnorm(qmul(qyaw(bs->w.z * h), bs->q));
        }
    }
    eval_forces(w, k1, w->st.t + h, &F, 1);
    w->st.forces_valid = 1;
    for (int b = 0; b < s->n_bodies; b++) {
        body_state *bs = &w->st.body[b];
        if (w->asleep[b])
            continue;
        bs->f = F.f[b];
        bs->tau = F.tau[b];
        bs->v = v3madd(bs->v, F.f[b], 0.5 * h * w->inv_mass[b]);
        if (is_load(w, b)) {
            vec3 L = v3madd(Lh[b], F.tau[b], 0.5 * h);
            bs->w = inv_inertia_apply(w, b, L);
        } else if (turns(w, b)) {
            bs->w.z += 0.5 * h * F.tau[b].z / w->inertia[b].z;
        }
    }
}

/* Substeps for one step of dt: enough that omega_max h <= 1 for the stiffest rope or
 * contact, where omega_max is bounded per body by summing the stiffness attached to it
 * (a Gershgorin bound on M^-1 K), with the lever arm of off-centre attachments. */
static void cand_any(int i, void *ctx)
{
    (void)i;
    *(int *)ctx = 1;
}

int sim_dyn_substeps(world *w, const sim_kin *kin, double dt)
{
    const scenario *s = &w->def;
    double om2[SIM_MAX_BODIES];
    for (int b = 0; b < s->n_bodies; b++) {
        /* A body touching, or about to touch, the ground or an obstacle needs the contact
         * springs resolved: their critical damping is stable only for omega h well under 1,
         * so they count four times their natural frequency. A body in the air does not. */
        const body_state *bs = &w->st.body[b];
        om2[b] = 0;
        double margin = 0.05 + 2.0 * v3len(bs->v) * dt;
        vec3 ext = v3add(body_extent(w, b), v3(margin, margin, margin));
        int near = bs->support_n > 0 || bs->x.z - ext.z <= s->ground_z;
        if (!near)
            sim_grid_query(&w->grid, v3sub(bs->x, ext), v3add(bs->x, ext), cand_any, &near);
        double rb = v3len(ext);
        for (int j = 0; j < s->n_bodies && !near; j++) {
            if (j == b || w->rigged[b][j])
                continue;
            vec3 d = v3sub(w->st.body[j].x, bs->x);
            double rj = v3len(body_extent(w, j)) + margin;
            near = v3dot(d, d) <= (rj + rb) * (rj + rb);
        }
        /* Of the crane parts in reach this step, one that is closer than the body and a part
         * (at up to 3 m/s) can travel in the step. A hook block is a point mass on one
         * sphere: velocity Verlet keeps its critically damped spring stable up to
         * omega h = 2 / (1 + sqrt 2) = 0.83, so sqrt 2 times its frequency (omega h <= 0.71)
         * is enough; a load's box can also rock on its points, so it counts four times, as
         * on the ground. */
        int near_part = 0;
        if (!near && w->n_pcand[b] > 0) {
            sim_obb bb = body_obb(w, b);
            double mp = margin + 6.0 * dt;
            bb.h = v3add(bb.h, v3(mp, mp, mp));
            bb.r = v3len(bb.h);
            for (int i = 0; i < w->n_pcand[b] && !near_part; i++)
                near_part = sim_contact_overlap(
                    &bb, &w->parts.box[w->pcand[b][i] >> 8][w->pcand[b][i] & 0xff]);
        }
        om2[b] = near || (near_part && is_load(w, b)) ? 16.0 * CONTACT_OMEGA * CONTACT_OMEGA
                 : near_part                          ? 2.0 * CONTACT_OMEGA * CONTACT_OMEGA
                                                      : 0.0;
        if (turns(w, b) && !is_load(w, b))
            om2[b] += ROTATOR_OMEGA * ROTATOR_OMEGA;
    }
    /* Each rope adds to the bound of the bodies at its ends: k times the inverse effective
     * mass of the attachment point along the rope (1/m + (r x u) I^-1 (r x u)), plus the
     * coupling term k sqrt(e_i e_j) when both ends are bodies (Gershgorin on the mass-
     * normalised stiffness). */
    for (int r = 0; r < s->n_ropes; r++) {
        const rope_def *rd = &s->ropes[r];
        if (w->st.rope[r].off_hook)
            continue;
        double k = sim_dyn_rope_keff(w, r);
        const rope_end *ends[2] = {&rd->top, &rd->bottom};
        vec3 p[2];
        for (int e = 0; e < 2; e++)
            p[e] = sim_dyn_rope_end_pos(w, kin, ends[e]);
        vec3 u = v3norm(v3sub(p[0], p[1]));
        double eff[2] = {0, 0};
        for (int e = 0; e < 2; e++) {
            if (ends[e]->kind != END_BODY)
                continue;
            int bb = ends[e]->a;
            eff[e] = w->inv_mass[bb];
            if (is_load(w, bb)) {
                vec3 ru = v3cross(v3sub(p[e], w->st.body[bb].x), u);
                eff[e] += v3dot(ru, inv_inertia_apply(w, bb, ru));
            } else if (turns(w, bb)) {
                vec3 ru = v3cross(v3sub(p[e], w->st.body[bb].x), u);
                eff[e] += ru.z * ru.z / w->inertia[bb].z;
            }
        }
        for (int e = 0; e < 2; e++)
            if (ends[e]->kind == END_BODY)
                om2[ends[e]->a] += k * (eff[e] + sqrt(eff[e] * eff[1 - e]));
    }
    double om2_max = 0; /* a NaN bound is ignored, as fmax did */
    for (int b = 0; b < s->n_bodies; b++)
        om2_max = om2[b] > om2_max ? om2[b] : om2_max;
    double om = sqrt(om2_max);
    double n = ceil(dt * om / 1.0);
    if (!(n >= 1))
        n = 1;
    if (n > 512)
        n = 512;
    return (int)n;
}

/* Dense Gaussian elimination with partial pivoting; returns 0, or -1 if singular. */
static int solve_dense(int n, double *A, double *x, double *b)
{
    for (int c = 0; c < n; c++) {
        int piv = c;
        for (int r = c + 1; r < n; r++)
            if (fabs(A[r * n + c]) > fabs(A[piv * n + c]))
                piv = r;
        if (fabs(A[piv * n + c]) < 1e-300)
            return -1;
        if (piv != c) {
            for (int k = 0; k < n; k++) {
                double t = A[c * n + k];
                A[c * n + k] = A[piv * n + k];
                A[piv * n + k] = t;
            }
            double t = b[c];
            b[c] = b[piv];
            b[piv] = t;
        }
        for (int r = c + 1; r < n; r++) {
            double f = A[r * n + c] / A[c * n + c];
            for (int k = c; k < n; k++)
                A[r * n + k] -= f * A[c * n + k];
            b[r] -= f * b[c];
        }
    }
    for (int r = n - 1; r >= 0; r--) {
        double sum = b[r];
        for (int k = r + 1; k < n; k++)
            sum -= A[r * n + k] * x[k];
        x[r] = sum / A[r * n + r];
    }
    return 0;
}

/* Smallest gap between a body and the ground, or 0 when it is within 2 cm above an
 * obstacle (m). */
static double body_gap(world *w, int b)
{
    /* The body's own list: every substep fills it afresh before it is used. */
    sim_cand_list *cl = &w->cand[b];
    body_candidates(w, b, 0.1, cl);
    double gap = w->st.body[b].x.z - body_extent(w, b).z - w->def.ground_z;
    sim_obb bb = body_obb(w, b);
    bb.c.z -= 0.02;
    sim_manifold m;
    sim_deck_motion dm;
    sim_kin_deck_motion(&w->def, w->st.t, &dm);
    for (int c = 0; c < cl->n; c++) {
        sim_obb ob = sim_collision_obstacle_box_at(w, cl->idx[c], &dm);
        if (manifold_vs_box(w, b, &bb, &ob, &m) > 0)
            gap = fmin(gap, 0.0);
    }
    return gap;
}

/* Acceleration of rope i's length (along u_i, top minus bottom) caused by a unit tension in
 * rope j, which pulls its bottom body along +u_j and its top body along -u_j; bodies resting
 * on a support are held fixed. */
static double length_accel(const world *w, const int *fixed, const vec3 *u, const vec3 *pt,
                           const vec3 *pb, int i, int j)
{
    const rope_def *ri = &w->def.ropes[i], *rj = &w->def.ropes[j];
    double aij = 0;
    const rope_end *ei[2] = {&ri->top, &ri->bottom};
    vec3 epi[2] = {pt[i], pb[i]};
    double sgn_i[2] = {1, -1};
    const rope_end *ej[2] = {&rj->top, &rj->bottom};
    vec3 epj[2] = {pt[j], pb[j]};
    double sgn_j[2] = {-1, 1};
    for (int a = 0; a < 2; a++) {
        if (ei[a]->kind != END_BODY || fixed[ei[a]->a])
            continue;
        for (int c = 0; c < 2; c++) {
            if (ej[c]->kind != END_BODY || ej[c]->a != ei[a]->a)
                continue;
            int b = ei[a]->a;
            vec3 f = v3scale(u[j], sgn_j[c]);
            vec3 acc_b = v3scale(f, w->inv_mass[b]);
            if (is_load(w, b)) {
                vec3 rj_ = v3sub(epj[c], w->st.body[b].x);
                vec3 alpha = inv_inertia_apply(w, b, v3cross(rj_, f));
                vec3 ri_ = v3sub(epi[a], w->st.body[b].x);
                acc_b = v3add(acc_b, v3cross(alpha, ri_));
            }
            aij += sgn_i[a] * v3dot(u[i], acc_b);
        }
    }
    return aij;
}

/* Rope tensions that hold the bodies where they are, at rest, in the instant of release:
 * solve for tensions T such that no rope's length accelerates (J M^-1 J^T T = -J M^-1 f),
 * with bodies that rest on a support held fixed, dropping ropes that would have to push
 * (an active set). Then set each rope's unstretched length so that it carries T. */
void sim_dyn_prestretch(world *w, const sim_kin *k)
{
    const scenario *s = &w->def;
    int n = s->n_ropes;
    if (n == 0)
        return;
    int fixed[SIM_MAX_BODIES];
    for (int b = 0; b < s->n_bodies; b++)
        fixed[b] = body_gap(w, b) < 0.02;
    vec3 u[SIM_MAX_ROPES], pt[SIM_MAX_ROPES], pb[SIM_MAX_ROPES];
    double len[SIM_MAX_ROPES];
    for (int r = 0; r < n; r++) {
        pt[r] = sim_dyn_rope_end_pos(w, k, &s->ropes[r].top);
        pb[r] = sim_dyn_rope_end_pos(w, k, &s->ropes[r].bottom);
        vec3 d = v3sub(pt[r], pb[r]);
        len[r] = v3len(d);
        u[r] = len[r] > 1e-9 ? v3scale(d, 1.0 / len[r]) : v3(0, 0, 1);
    }
    /* A sling whose length the scenario gave keeps it: its tension is known (zero when it
     * is longer than its span) and only the others are solved for. */
    int active[SIM_MAX_ROPES];
    double Tk[SIM_MAX_ROPES] = {0};
    for (int r = 0; r < n; r++) {
        /* A rigged sling off the hook carries nothing and is left out. */
        int off = w->st.rope[r].off_hook;
        active[r] = len[r] > 1e-6 && !s->ropes[r].length_given && !off;
        if (s->ropes[r].length_given && !off && len[r] > w->st.rope[r].length0_m)
            Tk[r] = sim_dyn_rope_keff(w, r) * (len[r] - w->st.rope[r].length0_m);
    }
    double T[SIM_MAX_ROPES] = {0};
    for (int iter = 0; iter <= n; iter++) {
        int idx[SIM_MAX_ROPES], m = 0;
        for (int r = 0; r < n; r++)
            if (active[r])
                idx[m++] = r;
        if (m == 0)
            break;
        /* Acceleration of rope end e due to a force f at point p on its body. */
        double A[SIM_MAX_ROPES * SIM_MAX_ROPES], rhs[SIM_MAX_ROPES], x[SIM_MAX_ROPES];
        for (int i = 0; i < m; i++) {
            const rope_def *ri = &s->ropes[idx[i]];
            /* rhs: length acceleration under gravity alone. */
            double acc = 0;
            if (ri->top.kind == END_BODY && !fixed[ri->top.a])
                acc += -s->gravity * u[idx[i]].z;
            if (ri->bottom.kind == END_BODY && !fixed[ri->bottom.a])
                acc -= -s->gravity * u[idx[i]].z;
            rhs[i] = -acc;
            for (int k2 = 0; k2 < n; k2++)
                if (Tk[k2] > 0)
                    rhs[i] -= length_accel(w, fixed, u, pt, pb, idx[i], k2) * Tk[k2];
            for (int j = 0; j < m; j++) {
                double aij = length_accel(w, fixed, u, pt, pb, idx[i], idx[j]);
                A[i * m + j] = aij;
            }
            A[i * m + i] += 1e-12 * (fabs(A[i * m + i]) + 1e-12);
        }
        if (solve_dense(m, A, x, rhs) != 0)
            break;
        int changed = 0;
        for (int i = 0; i < m; i++) {
            T[idx[i]] = x[i];
            if (x[i] < 0) {
                active[idx[i]] = 0;
                T[idx[i]] = 0;
                changed = 1;
            }
        }
        if (!changed)
            break;
    }
    /* T = n EA (l - L0) / L0  =>  L0 = n EA l / (n EA + T). */
    for (int r = 0; r < n; r++) {
        const rope_def *rd = &s->ropes[r];
        double nea = (double)(rd->falls > 0 ? rd->falls : 1) * rd->ea_n;
        double l0 = active[r] ? nea * len[r] / (nea + T[r]) : w->st.rope[r].length0_m;
        w->st.rope[r].length0_m = l0;
        w->st.rope[r].length_m = len[r];
        w->st.rope[r].tension_n = active[r] ? T[r] : Tk[r];
    }
    /* Hoists carry the length of their ropes (the mean, when one drum drives several). */
    for (int c = 0; c < s->n_cranes; c++) {
        for (int a = 0; a < s->cranes[c].n_axes; a++) {
            if (s->cranes[c].axes[a].kind != AXIS_HOIST)
                continue;
            double sum = 0;
            int cnt = 0;
            for (int r = 0; r < n; r++)
                if (s->ropes[r].kind == ROPE_HOIST && s->ropes[r].crane == c &&
                    s->ropes[r].hoist_axis == a) {
                    sum += w->st.rope[r].length0_m;
                    cnt++;
                }
            if (cnt > 0)
                w->st.crane[c].q[a] = sum / cnt;
        }
    }
}

double sim_dyn_energy(const world *w)
{
    const scenario *s = &w->def;
    double e = 0;
    for (int b = 0; b < s->n_bodies; b++) {
        const body_state *bs = &w->st.body[b];
        double m = s->bodies[b].mass_kg;
        e += 0.5 * m * v3dot(bs->v, bs->v) + m * s->gravity * bs->x.z;
        if (is_load(w, b))
            e += 0.5 * v3dot(bs->w, inertia_apply(w, b, bs->w));
    }
    for (int r = 0; r < s->n_ropes; r++) {
        const rope_state *rs = &w->st.rope[r];
        double st = rs->length_m - rs->length0_m;
        if (st > 0 && !rs->off_hook)
            e += 0.5 * sim_dyn_rope_keff(w, r) * st * st;
    }
    return e;
}

/* Smallest and largest eigenvalue of the symmetric n x n matrix a (destroyed), by cyclic
 * Jacobi rotations: n is at most SIM_MAX_BODIES, so a few sweeps converge. */
static void sym_eig_range(int n, double *a, double *lo, double *hi)
{
    for (int sweep = 0; sweep < 30; sweep++) {
        double off = 0, diag = 0;
        for (int p = 0; p < n; p++)
            for (int q = 0; q < n; q++)
                if (p != q)
                    off += a[p * n + q] * a[p * n + q];
                else
                    diag += a[p * n + q] * a[p * n + q];
        if (off <= 1e-30 * diag)
            break;
        for (int p = 0; p < n; p++)
            for (int q = p + 1; q < n; q++) {
                double apq = a[p * n + q];
                if (apq == 0)
                    continue;
                double theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                double t = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
                double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
                for (int k = 0; k < n; k++) {
                    double akp = a[k * n + p], akq = a[k * n + q];
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for (int k = 0; k < n; k++) {
                    double apk = a[p * n + k], aqk = a[q * n + k];
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
            }
    }
    *lo = INFINITY;
    *hi = -INFINITY;
    for (int p = 0; p < n; p++) {
        *lo = fmin(*lo, a[p * n + p]);
        *hi = fmax(*hi, a[p * n + p]);
    }
}

/* The same for 3 x 3 in closed form (the trigonometric solution of the characteristic
 * cubic, Smith 1961): a hook-beam-hook tandem is three bodies. */
static void sym3_eig_range(const double *a, double *lo, double *hi)
{
    double p1 = a[1] * a[1] + a[2] * a[2] + a[5] * a[5];
    double q = (a[0] + a[4] + a[8]) / 3.0;
    double p2 =
        (a[0] - q) * (a[0] - q) + (a[4] - q) * (a[4] - q) + (a[8] - q) * (a[8] - q) + 2.0 * p1;
    double p = sqrt(p2 / 6.0);
    if (!(p > 1e-300 * (fabs(q) + 1e-300))) {
        *lo = *hi = q;
        return;
    }
    double b[9];
    for (int i = 0; i < 9; i++)
        b[i] = (a[i] - (i % 4 == 0 ? q : 0.0)) / p;
    double r = 0.5 * (b[0] * (b[4] * b[8] - b[5] * b[7]) - b[1] * (b[3] * b[8] - b[5] * b[6]) +
                      b[2] * (b[3] * b[7] - b[4] * b[6]));
    double phi = r <= -1 ? M_PI / 3.0 : r >= 1 ? 0.0 : acos(r) / 3.0;
    *hi = q + 2.0 * p * cos(phi);
    *lo = q + 2.0 * p * cos(phi + 2.0 * M_PI / 3.0);
}

/* Lowest and highest eigenvalue of K x = lam M x (n x n, symmetric, M positive definite):
 * with M = L L^T (Cholesky), those of L^-1 K L^-T. M diagonal is the common case. Both
 * matrices are destroyed; returns -1 when M is not positive definite. */
static int gen_eig_range(int n, double *K, double *M, double *lo, double *hi)
{
    if (n == 1) {
        if (!(M[0] > 0))
            return -1;
        *lo = *hi = K[0] / M[0];
        return 0;
    }
    if (n == 2) {
        /* det(K - lam M) = 0: a lam^2 + b lam + c = 0 with a = det M > 0. */
        double a = M[0] * M[3] - M[1] * M[2];
        if (!(M[0] > 0) || !(a > 0))
            return -1;
        double b = -(K[0] * M[3] + K[3] * M[0] - K[1] * M[2] - K[2] * M[1]);
        double c = K[0] * K[3] - K[1] * K[2];
        double disc = sqrt(fmax(0.0, b * b - 4.0 * a * c));
        *lo = (-b - disc) / (2.0 * a);
        *hi = (-b + disc) / (2.0 * a);
        return 0;
    }
    for (int j = 0; j < n; j++) {
        double d = M[j * n + j];
        for (int k = 0; k < j; k++)
            d -= M[j * n + k] * M[j * n + k];
        if (!(d > 0))
            return -1;
        d = sqrt(d);
        M[j * n + j] = d;
        for (int i = j + 1; i < n; i++) {
            double v = M[i * n + j];
            for (int k = 0; k < j; k++)
                v -= M[i * n + k] * M[j * n + k];
            M[i * n + j] = v / d;
        }
    }
    /* K <- L^-1 K (forward substitution on each column), then K <- K L^-T (on each row). */
    for (int c = 0; c < n; c++)
        for (int i = 0; i < n; i++) {
            double v = K[i * n + c];
            for (int k = 0; k < i; k++)
                v -= M[i * n + k] * K[k * n + c];
            K[i * n + c] = v / M[i * n + i];
        }
    for (int r = 0; r < n; r++)
        for (int i = 0; i < n; i++) {
            double v = K[r * n + i];
            for (int k = 0; k < i; k++)
                v -= M[i * n + k] * K[r * n + k];
            K[r * n + i] = v / M[i * n + i];
        }
    for (int i = 0; i < n; i++) /* symmetric up to rounding: make it exactly so */
        for (int j = i + 1; j < n; j++)
            K[i * n + j] = K[j * n + i] = 0.5 * (K[i * n + j] + K[j * n + i]);
    if (n == 1) {
        *lo = *hi = K[0];
    } else if (n == 2) {
        double tr = K[0] + K[3], det = K[0] * K[3] - K[1] * K[2];
        double disc = sqrt(fmax(0.0, 0.25 * tr * tr - det));
        *lo = 0.5 * tr - disc;
        *hi = 0.5 * tr + disc;
    } else if (n == 3) {
        sym3_eig_range(K, lo, hi);
    } else {
        sym_eig_range(n, K, lo, hi);
    }
    return 0;
}

/* A load hung on two or more taut legs that all start at one top end (a hook block's, or a
 * crane tip's) is on a bridle: the legs hold it as one rigid pendulum below their meeting
 * point, its swing angle (x_load - x_top) / L set by the sideways motion, L the height of the
 * meeting point over its centre of mass. Its swing inertia I then adds I / L^2 to the mass
 * matrix on the relative motion of load and top. Marks the legs and fills the bridle fields
 * of w; kr are the ropes' lateral stiffnesses. */
static void find_bridles(world *w, const double *kr)
{
    const scenario *s = &w->def;
    w->n_bridles = 0;
    for (int r = 0; r < s->n_ropes; r++)
        w->sway_leg[r] = 0;
    for (int b = 0; b < s->n_bodies; b++) {
        w->sway_bridle_top[b] = -2;
        if (!is_load(w, b))
            continue;
        int n = 0, same = 1;
        const rope_end *top = NULL;
        for (int r = 0; r < s->n_ropes; r++) {
            const rope_def *rd = &s->ropes[r];
            if (rd->bottom.kind != END_BODY || rd->bottom.a != b || !(kr[r] > 0))
                continue;
            if (top && (rd->top.kind != top->kind || rd->top.a != top->a ||
                        (top->kind == END_TIP && rd->top.b != top->b)))
                same = 0;
            top = &rd->top;
            n++;
        }
        if (n < 2 || !same)
            continue;
        for (int r = 0; r < s->n_ropes; r++) {
            const rope_def *rd = &s->ropes[r];
            w->sway_leg[r] |= rd->bottom.kind == END_BODY && rd->bottom.a == b && kr[r] > 0;
        }
        w->sway_bridle_top[b] = top->kind == END_BODY ? top->a : -1;
        w->n_bridles++;
    }
}

/* Caughey damping of the pendulum modes (seed 000 eq. 20) as its two-term series,
 * C = a0 M + a1 K (Rayleigh), which gives every mode of a hook and a load, and any chain of
 * two bodies, exactly the set ratio zeta when a0 = 2 zeta w1 w2 / (w1 + w2) and
 * a1 = 2 zeta / (w1 + w2), w1 and w2 the lowest and highest pendulum frequencies (modes in
 * between, with three or more bodies, get a little less). K is the linearised lateral
 * stiffness of the hung bodies: each taut rope stiffens the relative sideways motion of its
 * ends by W / h, its tension's vertical part over the height from its top to the centre of
 * mass of the body it holds (T / l for a plumb rope; the legs of a bridle add up to m g / L
 * with L from their meeting point to the load's centre). M is the bodies' masses, and for a
 * load on a bridle its swing inertia I / L^2 on its motion relative to the legs' top (seed
 * 000 eq. 18's rigid lower element: a box slung to its corners swings slower than a point
 * mass, and its rotation must be damped too). The frequencies are those of K x = w^2 M x
 * along x and along y (a box's inertia differs), the lowest and the highest of both.
 * a1 K acts across each rope, and for a bridle across the line from the meeting point to the
 * centre of mass (the legs' own dampers would act at the corners, off that line); a0 M on
 * each body's velocity relative to its suspension, and on a bridled load's swing rate. */
void sim_dyn_sway(world *w, const sim_kin *k)
{
    const scenario *s = &w->def;
    for (int b = 0; b < s->n_bodies; b++) {
        w->sway_body[b][0] = w->sway_body[b][1] = 0;
        w->sway_crane[b] = -1;
        w->sway_tip[b] = 0;
        w->sway_bridle[b][0] = w->sway_bridle[b][1] = 0;
        for (int i = 0; i < 4; i++)
            w->sway_rot[b][i] = 0;
        w->sway_bridle_top[b] = -2;
        w->sway_e1[b] = v3(1, 0, 0);
    }
    w->n_bridles = 0;
    for (int r = 0; r < s->n_ropes; r++) {
        w->sway_rope[r][0] = w->sway_rope[r][1] = 0;
        w->sway_leg[r] = 0;
    }
    double zeta = s->sway_damping_ratio;
    if (!(zeta > 0))
        return;
    double kr[SIM_MAX_ROPES], wr[SIM_MAX_ROPES], up_w[SIM_MAX_BODIES];
    int up[SIM_MAX_BODIES];
    for (int b = 0; b < s->n_bodies; b++) {
        up[b] = -1;
        up_w[b] = 0;
    }
    for (int r = 0; r < s->n_ropes; r++) {
        const rope_def *rd = &s->ropes[r];
        kr[r] = wr[r] = 0;
        double T = w->st.rope[r].tension_n;
        if (rd->bottom.kind != END_BODY || !(T > 0))
            continue;
        vec3 pt = sim_dyn_rope_end_pos(w, k, &rd->top);
        vec3 pb = sim_dyn_rope_end_pos(w, k, &rd->bottom);
        double l = v3len(v3sub(pt, pb));
        double h = pt.z - w->st.body[rd->bottom.a].x.z;
        double W = l > 1e-9 ? T * (pt.z - pb.z) / l : 0;
        if (!(W > 0) || !(h > 0.05))
            continue;
        kr[r] = W / h;
        wr[r] = W;
        if (W > up_w[rd->bottom.a]) {
            up_w[rd->bottom.a] = W;
            up[rd->bottom.a] = r;
        }
    }
    find_bridles(w, kr);
    /* Each body's suspension: up its strongest rope to a crane tip. */
    for (int b = 0; b < s->n_bodies; b++) {
        int cur = b;
        for (int depth = 0; depth < SIM_MAX_BODIES && up[cur] >= 0; depth++) {
            const rope_end *top = &s->ropes[up[cur]].top;
            if (top->kind == END_TIP) {
                w->sway_crane[b] = top->a;
                w->sway_tip[b] = top->b;
                break;
            }
            cur = top->a;
        }
    }
    /* Groups of bodies joined by taut ropes (union by smallest index). */
    int grp[SIM_MAX_BODIES];
    for (int b = 0; b < s->n_bodies; b++)
        grp[b] = b;
    for (int changed = 1, pass = 0; changed && pass < SIM_MAX_BODIES; pass++) {
        changed = 0;
        for (int r = 0; r < s->n_ropes; r++) {
            const rope_def *rd = &s->ropes[r];
            if (kr[r] > 0 && rd->top.kind == END_BODY) {
                int a = rd->top.a, b = rd->bottom.a;
                int g = grp[a] < grp[b] ? grp[a] : grp[b];
                changed |= grp[a] != g || grp[b] != g;
                grp[a] = grp[b] = g;
            }
        }
    }
    /* Per bridled load: its lateral stiffness (the legs' sum) and the height L of the legs'
     * top over its centre of mass. */
    double kb[SIM_MAX_BODIES], Lb[SIM_MAX_BODIES], Hb[SIM_MAX_BODIES][3];
    for (int b = 0; b < s->n_bodies; b++) {
        kb[b] = 0;
        Lb[b] = 1;
        if (w->sway_bridle_top[b] < -1)
            continue;
        /* the horizontal block [hxx, hxy; hxy, hyy] of its inertia in the world frame */
        vec3 ix = inertia_apply(w, b, v3(1, 0, 0)), iy = inertia_apply(w, b, v3(0, 1, 0));
        Hb[b][0] = ix.x;
        Hb[b][1] = 0.5 * (ix.y + iy.x);
        Hb[b][2] = iy.y;
        double W = 0;
        for (int r = 0; r < s->n_ropes; r++)
            if (w->sway_leg[r] && s->ropes[r].bottom.a == b) {
                kb[b] += kr[r];
                W += wr[r];
            }
        Lb[b] = W / kb[b]; /* the legs' W / h summed: their tops are at one height */
    }
    for (int g = 0; g < s->n_bodies; g++) {
        int idx[SIM_MAX_BODIES], pos[SIM_MAX_BODIES], n = 0;
        for (int b = 0; b < s->n_bodies; b++) {
            pos[b] = -1;
            if (grp[b] == g && w->sway_crane[b] >= 0) {
                pos[b] = n;
                idx[n++] = b;
            }
        }
        if (n == 0)
            continue;
        double K[SIM_MAX_BODIES * SIM_MAX_BODIES] = {0};
        for (int r = 0; r < s->n_ropes; r++) {
            const rope_def *rd = &s->ropes[r];
            if (!(kr[r] > 0) || pos[rd->bottom.a] < 0)
                continue;
            int i = pos[rd->bottom.a];
            K[i * n + i] += kr[r];
            if (rd->top.kind == END_BODY && pos[rd->top.a] >= 0) {
                int j = pos[rd->top.a];
                K[j * n + j] += kr[r];
                K[i * n + j] -= kr[r];
                K[j * n + i] -= kr[r];
            }
        }
        /* The swing directions: a bridled load's principal axes of its horizontal inertia
         * (the first one's, if the group has more), else x and y. */
        vec3 e1 = v3(1, 0, 0);
        int first = -1;
        for (int i = 0; i < n && first < 0; i++)
            if (w->sway_bridle_top[idx[i]] >= -1)
                first = idx[i];
        if (first >= 0) {
            /* the eigenvector of its horizontal inertia block of the larger eigenvalue */
            double hxx = Hb[first][0], hxy = Hb[first][1], hyy = Hb[first][2];
            double dh = 0.5 * (hxx - hyy), lam = sqrt(dh * dh + hxy * hxy);
            vec3 v = dh >= 0 ? v3(dh + lam, hxy, 0) : v3(hxy, lam - dh, 0);
            if (v3dot(v, v) > 1e-300)
                e1 = v3norm(v);
        }
        vec3 e2 = v3(-e1.y, e1.x, 0);
        double a0[2], a1[2];
        int ok = 1;
        for (int d = 0; d < 2 && ok; d++) {
            double Kd[SIM_MAX_BODIES * SIM_MAX_BODIES], Md[SIM_MAX_BODIES * SIM_MAX_BODIES] = {0};
            memcpy(Kd, K, sizeof(double) * (size_t)(n * n));
            for (int i = 0; i < n; i++) {
                int b = idx[i];
                Md[i * n + i] += s->bodies[b].mass_kg;
                if (w->sway_bridle_top[b] < -1)
                    continue;
                /* A swing along e1 turns the load about e2, one along e2 about e1. */
                vec3 ax = d == 0 ? e2 : e1;
                double c = (ax.x * ax.x * Hb[b][0] + 2.0 * ax.x * ax.y * Hb[b][1] +
                            ax.y * ax.y * Hb[b][2]) /
                           (Lb[b] * Lb[b]);
                Md[i * n + i] += c;
                int t = w->sway_bridle_top[b];
                if (t >= 0 && pos[t] >= 0) {
                    int j = pos[t];
                    Md[j * n + j] += c;
                    Md[i * n + j] -= c;
                    Md[j * n + i] -= c;
                }
            }
            double lo, hi;
            ok = gen_eig_range(n, Kd, Md, &lo, &hi) == 0 && lo > 0 && hi > 0;
            if (ok) {
                double w1 = sqrt(lo), w2 = sqrt(hi);
                a0[d] = 2.0 * zeta * w1 * w2 / (w1 + w2);
                a1[d] = 2.0 * zeta / (w1 + w2);
            }
            if (first < 0) { /* point masses: the same across */
                a0[1] = a0[0];
                a1[1] = a1[0];
                break;
            }
        }
        if (!ok)
            continue;
        for (int i = 0; i < n; i++) {
            int b = idx[i];
            w->sway_e1[b] = e1;
            for (int d = 0; d < 2; d++) {
                w->sway_body[b][d] = a0[d] * s->bodies[b].mass_kg;
                if (w->sway_bridle_top[b] >= -1)
                    w->sway_bridle[b][d] = a1[d] * kb[b];
            }
            if (w->sway_bridle_top[b] >= -1) {
                /* (a0 along e1 on the turn about e2 = z x e1, a0 across on the turn about e1)
                 * times the horizontal block of the world inertia, held for the step. */
                vec3 ix = v3(Hb[b][0], Hb[b][1], 0), iy = v3(Hb[b][1], Hb[b][2], 0);
                double D[4] = {a0[0] * e2.x * e2.x + a0[1] * e1.x * e1.x,
                               a0[0] * e2.x * e2.y + a0[1] * e1.x * e1.y, 0, 0};
                D[2] = D[1];
                D[3] = a0[0] * e2.y * e2.y + a0[1] * e1.y * e1.y;
                w->sway_rot[b][0] = D[0] * ix.x + D[1] * ix.y;
                w->sway_rot[b][1] = D[0] * iy.x + D[1] * iy.y;
                w->sway_rot[b][2] = D[2] * ix.x + D[3] * ix.y;
                w->sway_rot[b][3] = D[2] * iy.x + D[3] * iy.y;
            }
        }
        for (int r = 0; r < s->n_ropes; r++)
            if (kr[r] > 0 && pos[s->ropes[r].bottom.a] >= 0 && !w->sway_leg[r])
                for (int d = 0; d < 2; d++)
                    w->sway_rope[r][d] = a1[d] * kr[r];
    }
}
