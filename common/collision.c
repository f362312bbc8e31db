/*
 * collision.c: which parts touch. The grid of grid.c finds the static obstacles near a
 * moving part, oriented boxes are tested with the separating-axis theorem, and the set of
 * touching pairs is kept in the world state so that the first touch gives one `collision`
 * event and the end of contact one `collision_end`. Loads may rest on the ground and on supports
 * (truck bed, cribbing, target pads) without an event; everything else that touches is a collision.
 */
#include "sim_local.h"

/* Participant codes (sim_local.h): kind in the top byte, then crane and index. */
enum { P_GROUND = SIM_P_GROUND, P_OBST = SIM_P_OBST, P_BODY = SIM_P_BODY, P_PART = SIM_P_PART };
#define PCODE(kind, a, b) SIM_PCODE(kind, a, b)
#define PKIND(c) (((c) >> 24) & 0xff)
#define PA(c) (((c) >> 16) & 0xff)
#define PB(c) ((c)&0xffff)

sim_obb sim_collision_obstacle_box_cs(const obstacle_def *o, double c, double s)
{
    sim_obb b;
    b.c = o->center;
    b.ax[0] = v3(c, s, 0);
    b.ax[1] = v3(-s, c, 0);
    b.ax[2] = v3(0, 0, 1);
    b.h = o->half;
    b.r = v3len(b.h);
    return b;
}

sim_obb sim_collision_obstacle_box_at(const world *w, int i, const sim_deck_motion *dm)
{
    const obstacle_def *o = &w->def.obstacles[i];
    sim_obb b = sim_collision_obstacle_box_cs(o, w->grid.cs[2 * i], w->grid.cs[2 * i + 1]);
    if (o->on_deck && dm) {
        b.c = xapply(&dm->x, b.c);
        for (int k = 0; k < 3; k++)
            b.ax[k] = xrotv(&dm->x, b.ax[k]);
    }
    return b;
}

sim_obb sim_collision_obstacle_box(const obstacle_def *o)
{
    return sim_collision_obstacle_box_cs(o, cos(o->yaw), sin(o->yaw));
}

/* A hook block is a sphere, tested as the box around it; a load is its box. */
sim_obb sim_collision_body_box(const body_def *bd, vec3 x, quat q)
{
    sim_obb b;
    b.c = x;
    if (bd->kind == BODY_HOOK) {
        b.ax[0] = v3(1, 0, 0);
        b.ax[1] = v3(0, 1, 0);
        b.ax[2] = v3(0, 0, 1);
        b.h = v3(bd->half.x, bd->half.x, bd->half.x);
    } else {
        b.ax[0] = qrot(q, v3(1, 0, 0));
        b.ax[1] = qrot(q, v3(0, 1, 0));
        b.ax[2] = qrot(q, v3(0, 0, 1));
        b.h = bd->half;
    }
    b.r = v3len(b.h);
    return b;
}

static sim_obb obb_of_body(const world *w, int i)
{
    return sim_collision_body_box(&w->def.bodies[i], w->st.body[i].x, w->st.body[i].q);
}

sim_obb sim_collision_part_box(const scenario *s, int c, int p, const xform *frames)
{
    const part_def *pd = &s->cranes[c].parts[p];
    const xform *f = &frames[pd->frame + 1];
    sim_obb b;
    b.c = xapply(f, pd->center);
    for (int k = 0; k < 3; k++)
        b.ax[k] = xaxis(f, k);
    b.h = pd->half;
    b.r = v3len(b.h);
    return b;
}

static double obb_radius(const sim_obb *b, vec3 axis)
{
    return b->h.x * fabs(v3dot(b->ax[0], axis)) + b->h.y * fabs(v3dot(b->ax[1], axis)) +
           b->h.z * fabs(v3dot(b->ax[2], axis));
}

/* Separating-axis test over the 15 candidate axes, after a bounding-sphere rejection: the
 * six face normals first, then the nine edge cross products. The test along an axis L,
 * |d.L| > r_a(L) + r_b(L), scales with |L| on both sides, so the cross products need no
 * normalising; near-parallel edge pairs (|L|^2 <= 1e-12) give no axis. */
static int separated_along(const sim_obb *a, const sim_obb *b, vec3 d, vec3 axis)
{
    return fabs(v3dot(d, axis)) > obb_radius(a, axis) + obb_radius(b, axis);
}

int sim_collision_overlap(const sim_obb *a, const sim_obb *b)
{
    vec3 d = v3sub(b->c, a->c);
    if (v3dot(d, d) > (a->r + b->r) * (a->r + b->r))
        return 0;
    for (int i = 0; i < 3; i++)
        if (separated_along(a, b, d, a->ax[i]) || separated_along(a, b, d, b->ax[i]))
            return 0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            vec3 x = v3cross(a->ax[i], b->ax[j]);
            if (v3dot(x, x) > 1e-12 && separated_along(a, b, d, x))
                return 0;
        }
    return 1;
}

static vec3 obb_closest(const sim_obb *b, vec3 p)
{
    vec3 d = v3sub(p, b->c), r = b->c;
    double h[3] = {b->h.x, b->h.y, b->h.z};
    for (int k = 0; k < 3; k++) {
        double t = v3dot(d, b->ax[k]);
        t = sim_clamp(t, -h[k], h[k]);
        r = v3madd(r, b->ax[k], t);
    }
    return r;
}

static void participant_name(const world *w, int code, char *buf, size_t n)
{
    switch (PKIND(code)) {
    case P_GROUND:
        sim_strlcpy(buf, "ground", n);
        break;
    case P_OBST:
        sim_strlcpy(buf, w->def.obstacles[PB(code)].id, n);
        break;
    case P_BODY:
        sim_strlcpy(buf, w->def.bodies[PB(code)].id, n);
        break;
    case P_PART: {
        const crane_def *c = &w->def.cranes[PA(code)];
        char tmp[2 * SIM_ID_LEN + 2];
        size_t lc = strlen(c->id), lp = strlen(c->parts[PB(code)].id);
        memcpy(tmp, c->id, lc);
        tmp[lc] = '/';
        memcpy(tmp + lc + 1, c->parts[PB(code)].id, lp + 1);
        sim_strlcpy(buf, tmp, n);
        break;
    }
    default:
        sim_strlcpy(buf, "?", n);
    }
}

typedef struct {
    int a[SIM_MAX_PAIRS * 2], b[SIM_MAX_PAIRS * 2];
    vec3 p[SIM_MAX_PAIRS * 2];
    int n;
} pair_set;

static void pair_add(pair_set *ps, int a, int b, vec3 p)
{
    if (a > b) {
        int t = a;
        a = b;
        b = t;
    }
    for (int i = 0; i < ps->n; i++)
        if (ps->a[i] == a && ps->b[i] == b)
            return;
    if (ps->n >= SIM_MAX_PAIRS * 2)
        return;
    ps->a[ps->n] = a;
    ps->b[ps->n] = b;
    ps->p[ps->n] = p;
    ps->n++;
}

typedef struct {
    const world *w;
    sim_obb box;
    int code;
    int structures_only;
    pair_set *ps;
    const sim_deck_motion *dm;
} obst_query;

static void obst_visit(int i, void *ctx)
{
    obst_query *q = ctx;
    const obstacle_def *o = &q->w->def.obstacles[i];
    if (q->structures_only && o->kind != OBST_STRUCTURE)
        return;
    sim_obb ob = sim_collision_obstacle_box_at(q->w, i, q->dm);
    if (!sim_contact_overlap(&q->box, &ob))
        return;
    vec3 p1 = obb_closest(&ob, q->box.c);
    vec3 p = v3scale(v3add(p1, obb_closest(&q->box, p1)), 0.5);
    pair_add(q->ps, q->code, PCODE(P_OBST, 0, i), p);
}

static void query_obstacles(world *w, const sim_obb *b, int code, int structures_only, pair_set *ps,
                            const sim_deck_motion *dm)
{
    obst_query q = {w, *b, code, structures_only, ps, dm};
    /* A big box (a 50 m jib, whose bounding sphere covers the site) is looked up by its own
     * world-aligned bounds, a strip; a small one by its sphere's, which costs less to make.
     * Every obstacle the box overlaps is in either. */
    vec3 e = v3(b->r, b->r, b->r);
    if (b->r > 4.0) {
        const vec3 *ax = b->ax;
        e = v3(1e-9 + b->h.x * fabs(ax[0].x) + b->h.y * fabs(ax[1].x) + b->h.z * fabs(ax[2].x),
               1e-9 + b->h.x * fabs(ax[0].y) + b->h.y * fabs(ax[1].y) + b->h.z * fabs(ax[2].y),
               1e-9 + b->h.x * fabs(ax[0].z) + b->h.y * fabs(ax[1].z) + b->h.z * fabs(ax[2].z));
    }
    sim_grid_query(&w->grid, v3sub(b->c, e), v3add(b->c, e), obst_visit, &q);
}

/* Are bodies x and y rigged to each other by a sling? Then they may touch. */
static int rigged_together(const world *w, int x, int y)
{
    for (int r = 0; r < w->def.n_ropes; r++) {
        const rope_def *rd = &w->def.ropes[r];
        if (rd->top.kind == END_BODY && rd->bottom.kind == END_BODY &&
            ((rd->top.a == x && rd->bottom.a == y) || (rd->top.a == y && rd->bottom.a == x)))
            return 1;
    }
    return 0;
}

/* Velocity of a participant at point p, for the impact speed of a new contact. A crane
 * part's comes from a backward difference of its frame over the last step. */
static vec3 participant_velocity(const world *w, int code, vec3 p, const sim_deck_motion *dm)
{
    const world_state *st = &w->st;
    switch (PKIND(code)) {
    case P_OBST:
        /* A part of the vessel moves with the deck: the impact speed is relative to it. */
        if (w->def.obstacles[PB(code)].on_deck)
            return v3add(dm->v, v3cross(dm->w, v3sub(p, dm->o)));
        return v3(0, 0, 0);
    case P_BODY: {
        const body_state *bs = &st->body[PB(code)];
        return v3add(bs->v, v3cross(bs->w, v3sub(p, bs->x)));
    }
    case P_PART: {
        int c = PA(code);
        const scenario *s = &w->def;
        double qprev[SIM_MAX_AXES];
        for (int a = 0; a < SIM_MAX_AXES; a++)
            qprev[a] = st->crane[c].q[a] - st->crane[c].qd[a] * s->dt;
        int frame = s->cranes[c].parts[PB(code)].frame;
        xform now = sim_kin_frame(s, c, st->crane[c].q, st->t, frame);
        xform prev = sim_kin_frame(s, c, qprev, st->t - s->dt, frame);
        /* The point as fixed in the part's frame, where it was a step ago. */
        vec3 d = v3sub(p, now.p);
        vec3 local = v3(now.r[0] * d.x + now.r[3] * d.y + now.r[6] * d.z,
                        now.r[1] * d.x + now.r[4] * d.y + now.r[7] * d.z,
                        now.r[2] * d.x + now.r[5] * d.y + now.r[8] * d.z);
        return v3scale(v3sub(p, xapply(&prev, local)), 1.0 / s->dt);
    }
    default:
        return v3(0, 0, 0);
    }
}

/* Is body i asleep where it was at the last update, and in no pair then? Then its tests
 * give what they gave (nothing): its box and the obstacles have not moved, and no crane part
 * or other body comes within its sleeping gap (dynamics.c, sim_dyn_sleep()). */
static int frozen_alone(const world *w, int i)
{
    const world_state *st = &w->st;
    if (!w->asleep[i] || !w->coll_valid ||
        memcmp(&w->coll_x[i], &st->body[i].x, sizeof(vec3)) != 0 ||
        memcmp(&w->coll_q[i], &st->body[i].q, sizeof(quat)) != 0)
        return 0;
    int code = PCODE(P_BODY, 0, i);
    for (int k = 0; k < st->n_pairs; k++)
        if (st->pairs[k].a == code || st->pairs[k].b == code)
            return 0;
    return 1;
}

void sim_collision_update(world *w, const sim_frameset *frames)
{
    const scenario *s = &w->def;
    world_state *st = &w->st;
    pair_set ps;
    ps.n = 0;
    (void)frames;
    sim_deck_motion dm;
    sim_kin_deck_motion(s, st->t, &dm);
    sim_obb(*parts)[SIM_MAX_PARTS] = w->parts.box; /* at these frames (world.c) */
    int frozen[SIM_MAX_BODIES];
    for (int i = 0; i < s->n_bodies; i++)
        frozen[i] = frozen_alone(w, i);
    for (int i = 0; i < s->n_bodies; i++) {
        sim_obb bi = obb_of_body(w, i);
        int code = PCODE(P_BODY, 0, i);
        int hook = s->bodies[i].kind == BODY_HOOK;
        /* A load may rest on supports; a hook block touching anything is a collision. */
        if (!frozen[i])
            query_obstacles(w, &bi, code, !hook, &ps, &dm);
        if (hook && bi.c.z - bi.h.z <= s->ground_z)
            pair_add(&ps, code, PCODE(P_GROUND, 0, 0), v3(bi.c.x, bi.c.y, s->ground_z));
        /* Only the parts within the step's reach of the body (dynamics.c, w->pcand) can
         * touch it, and the tracks, which are no candidates since they push nothing. */
        for (int k = 0; k < w->n_pcand[i]; k++) {
            int c = w->pcand[i][k] >> 8, p = w->pcand[i][k] & 0xff;
            if (sim_contact_overlap(&bi, &parts[c][p]))
                pair_add(&ps, code, PCODE(P_PART, c, p), obb_closest(&parts[c][p], bi.c));
        }
        for (int c = 0; c < s->n_cranes; c++)
            for (int p = 0; p < s->cranes[c].n_parts; p++)
                if (s->cranes[c].parts[p].kind == PART_TRACKS &&
                    sim_collision_overlap(&bi, &parts[c][p]))
                    pair_add(&ps, code, PCODE(P_PART, c, p), obb_closest(&parts[c][p], bi.c));
        for (int j = i + 1; j < s->n_bodies; j++) {
            if (frozen[i] || frozen[j] || rigged_together(w, i, j))
                continue;
            sim_obb bj = obb_of_body(w, j);
            if (sim_contact_overlap(&bi, &bj))
                pair_add(&ps, code, PCODE(P_BODY, 0, j), obb_closest(&bj, bi.c));
        }
    }
    for (int c = 0; c < s->n_cranes; c++)
        for (int p = 0; p < s->cranes[c].n_parts; p++) {
            if (s->cranes[c].parts[p].kind == PART_TRACKS)
                continue;
            query_obstacles(w, &parts[c][p], PCODE(P_PART, c, p), 1, &ps, &dm);
            for (int c2 = c + 1; c2 < s->n_cranes; c2++)
                for (int p2 = 0; p2 < s->cranes[c2].n_parts; p2++)
                    if (sim_collision_overlap(&parts[c][p], &parts[c2][p2]))
                        pair_add(&ps, PCODE(P_PART, c, p), PCODE(P_PART, c2, p2),
                                 obb_closest(&parts[c2][p2], parts[c][p].c));
        }
    /* New pairs start a collision; pairs no longer touching end one. */
    char na[2 * SIM_ID_LEN + 2], nb[2 * SIM_ID_LEN + 2];
    for (int i = 0; i < st->n_pairs; i++) {
        int found = 0;
        for (int j = 0; j < ps.n && !found; j++)
            found = ps.a[j] == st->pairs[i].a && ps.b[j] == st->pairs[i].b;
        if (!found) {
            participant_name(w, st->pairs[i].a, na, sizeof na);
            participant_name(w, st->pairs[i].b, nb, sizeof nb);
            sim_event_emit(&w->events, st->tick, EV_COLLISION_END, na, nb, v3(0, 0, 0), 0);
        }
    }
    for (int j = 0; j < ps.n; j++) {
        int found = 0;
        for (int i = 0; i < st->n_pairs && !found; i++)
            found = ps.a[j] == st->pairs[i].a && ps.b[j] == st->pairs[i].b;
        if (!found) {
            vec3 va = participant_velocity(w, ps.a[j], ps.p[j], &dm);
            vec3 vb = participant_velocity(w, ps.b[j], ps.p[j], &dm);
            participant_name(w, ps.a[j], na, sizeof na);
            participant_name(w, ps.b[j], nb, sizeof nb);
            sim_event_emit(&w->events, st->tick, EV_COLLISION, na, nb, ps.p[j],
                           v3len(v3sub(va, vb)));
        }
    }
    for (int i = 0; i < s->n_bodies; i++) {
        w->coll_x[i] = st->body[i].x;
        w->coll_q[i] = st->body[i].q;
    }
    w->coll_valid = 1;
    st->n_pairs = ps.n < SIM_MAX_PAIRS ? ps.n : SIM_MAX_PAIRS;
    for (int j = 0; j < st->n_pairs; j++) {
        st->pairs[j].a = ps.a[j];
        st->pairs[j].b = ps.b[j];
    }
}
