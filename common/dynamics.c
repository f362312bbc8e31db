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
 */
#include "sim_local.h"

#include <stdlib.h>

#define CONTACT_OMEGA 60.0 /* rad/s: natural frequency of a body on its contacts */
#define CONTACT_ZETA 1.0   /* critically damped: no bounce, no jitter */

typedef struct {
    vec3 f[SIM_MAX_BODIES];
    vec3 tau[SIM_MAX_BODIES];
} forces;

static int is_load(const world *w, int b)
{
    return w->def.bodies[b].kind == BODY_LOAD;
}

/* The hook's sling points turn with its rotator; a load's points with the body. */
static vec3 body_point_world(const world *w, int b, vec3 local)
{
    const body_state *bs = &w->st.body[b];
    if (is_load(w, b))
        return v3add(bs->x, qrot(bs->q, local));
    const body_def *bd = &w->def.bodies[b];
    if (bd->crane < 0 || bd->rotator_axis < 0)
        return v3add(bs->x, local);
    double yaw = w->st.crane[bd->crane].q[bd->rotator_axis];
    double c = cos(yaw), s = sin(yaw);
    return v3add(bs->x, v3(c * local.x - s * local.y, s * local.x + c * local.y, local.z));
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
    if (is_load(w, e->a))
        return v3add(bs->v, v3cross(bs->w, v3sub(p, bs->x)));
    return bs->v;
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

void sim_dyn_wind(const wind_def *wd, double t, vec3 *out)
{
    double s = wd->speed_mps;
    if (wd->gust_amp_mps != 0 && wd->gust_period_s > 0) {
        /* Two incommensurate sines: a gust pattern that does not repeat every period. */
        double ph = 2.0 * M_PI * t / wd->gust_period_s;
        s += wd->gust_amp_mps * (0.7 * sin(ph) + 0.3 * sin(2.618 * ph + 1.0));
    }
    *out = v3(s * cos(wd->direction_rad), s * sin(wd->direction_rad), 0);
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

/* Contact points of a body in its frame: 8 corners of a load, the centre of a hook. */
static int body_points(const world *w, int b, vec3 *pts, double *radius)
{
    const body_def *bd = &w->def.bodies[b];
    if (bd->kind == BODY_HOOK) {
        pts[0] = v3(0, 0, 0);
        *radius = bd->half.x;
        return 1;
    }
    *radius = 0;
    int n = 0;
    for (int i = 0; i < 8; i++)
        pts[n++] = v3((i & 1) ? bd->half.x : -bd->half.x, (i & 2) ? bd->half.y : -bd->half.y,
                      (i & 4) ? bd->half.z : -bd->half.z);
    return n;
}

/* Penetration of a sphere (radius r, r = 0 for a point) into an obstacle box: returns the
 * depth (> 0 when touching) and the outward normal. */
static inline double obstacle_penetration(const obstacle_def *o, double c, double s, vec3 p,
                                          double r, vec3 *n)
{
    vec3 d = v3sub(p, o->center);
    vec3 l = v3(c * d.x + s * d.y, -s * d.x + c * d.y, d.z);
    vec3 q = v3(sim_clamp(l.x, -o->half.x, o->half.x), sim_clamp(l.y, -o->half.y, o->half.y),
                sim_clamp(l.z, -o->half.z, o->half.z));
    vec3 dl = v3sub(l, q);
    double d2 = v3dot(dl, dl);
    vec3 nl;
    double pen;
    if (d2 > 1e-24) {
        /* outside: most calls (every corner near an obstacle's box) end here, before the
         * square root */
        if (d2 >= r * r)
            return -1;
        double dist = sqrt(d2);
        nl = v3scale(dl, 1.0 / dist);
        pen = r - dist;
    } else {
        /* Inside: push out through the nearest face. */
        double px = o->half.x - fabs(l.x), py = o->half.y - fabs(l.y), pz = o->half.z - fabs(l.z);
        if (pz <= px && pz <= py) {
            nl = v3(0, 0, l.z >= 0 ? 1 : -1);
            pen = pz;
        } else if (px <= py) {
            nl = v3(l.x >= 0 ? 1 : -1, 0, 0);
            pen = px;
        } else {
            nl = v3(0, l.y >= 0 ? 1 : -1, 0);
            pen = py;
        }
        pen += r;
    }
    *n = v3(c * nl.x - s * nl.y, s * nl.x + c * nl.y, nl.z);
    return pen;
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
    return w->reach.idx ? 0 : SIM_ENOMEM;
}

void sim_dyn_deinit(world *w)
{
    for (int b = 0; b < SIM_MAX_BODIES; b++) {
        free(w->cand[b].idx);
        w->cand[b].idx = NULL;
    }
    free(w->reach.idx);
    w->reach.idx = NULL;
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

static void body_candidates(world *w, int b, double margin, sim_cand_list *cl)
{
    const body_state *bs = &w->st.body[b];
    vec3 e = v3add(body_extent(w, b), v3(margin, margin, margin));
    cl->n = 0;
    sim_grid_query(&w->grid, v3sub(bs->x, e), v3add(bs->x, e), cand_add, cl);
}

static void add_contacts(world *w, int b, const sim_cand_list *cl, forces *F, int commit)
{
    const body_def *bd = &w->def.bodies[b];
    body_state *bs = &w->st.body[b];
    vec3 pts[8];
    double radius;
    int np = body_points(w, b, pts, &radius);
    /* Nothing near and well clear of the ground: no corner can touch (the common case of
     * a load in the air), so skip the corner loop. */
    if (cl->n == 0 && bs->x.z - body_extent(w, b).z > w->def.ground_z) {
        if (commit) {
            for (int i = 0; i < np; i++)
                bs->anchored[i] = 0;
            bs->n_contacts = np;
            bs->support_n = 0;
        }
        return;
    }
    /* A load's corners all lie in the sphere of radius |half| about its centre: an obstacle
     * that sphere does not reach is out of reach of every corner, one test instead of
     * eight. The sphere is grown by a part in 1e9 so that rounding never drops an obstacle
     * a corner touches. */
    if (np > 1) {
        double rs = (v3len(bd->half) + radius) * (1.0 + 1e-9) + 1e-9;
        sim_cand_list *reach = &w->reach;
        reach->n = 0;
        for (int c = 0; c < cl->n; c++) {
            int oi = cl->idx[c];
            vec3 on;
            if (obstacle_penetration(&w->def.obstacles[oi], w->grid.cs[2 * oi],
                                     w->grid.cs[2 * oi + 1], bs->x, rs, &on) > 0)
                reach->idx[reach->n++] = oi;
        }
        cl = reach;
    }
    double m = bd->mass_kg;
    /* A load usually stands on four corners; a hook on one point. */
    double share = bd->kind == BODY_LOAD ? 4.0 : 1.0;
    double kn = m * CONTACT_OMEGA * CONTACT_OMEGA / share;
    double cn = 2.0 * CONTACT_ZETA * sqrt(kn * m / share);
    double support = 0;
    for (int i = 0; i < np; i++) {
        vec3 p = is_load(w, b) ? v3add(bs->x, qrot(bs->q, pts[i])) : bs->x;
        double best = 0;
        vec3 n = v3(0, 0, 1);
        double mu = fmin(bd->friction, w->def.ground_friction);
        double gpen = w->def.ground_z - (p.z - radius);
        if (gpen > best)
            best = gpen;
        for (int c = 0; c < cl->n; c++) {
            int oi = cl->idx[c];
            vec3 on;
            double pen = obstacle_penetration(&w->def.obstacles[oi], w->grid.cs[2 * oi],
                                              w->grid.cs[2 * oi + 1], p, radius, &on);
            if (pen > best) {
                best = pen;
                n = on;
                mu = bd->friction;
            }
        }
        if (best <= 0) {
            if (commit)
                bs->anchored[i] = 0;
            continue;
        }
        vec3 r = v3sub(p, bs->x);
        vec3 vp = is_load(w, b) ? v3add(bs->v, v3cross(bs->w, r)) : bs->v;
        double vn = v3dot(vp, n);
        double fn = kn * best - cn * vn;
        if (fn < 0)
            fn = 0;
        vec3 f = v3scale(n, fn);
        /* Sticking friction: a tangential spring to where the point first touched, capped by
         * mu N; past the cap the anchor slides along. */
        vec3 vt = v3madd(vp, n, -vn);
        vec3 anchor = bs->anchored[i] ? bs->anchor[i] : p;
        vec3 disp = v3sub(p, anchor);
        disp = v3madd(disp, n, -v3dot(disp, n));
        vec3 ft = v3sub(v3scale(disp, -kn), v3scale(vt, cn));
        double ftl = v3len(ft), cap = mu * fn;
        if (ftl > cap && ftl > 0) {
            ft = v3scale(ft, cap / ftl);
            anchor = v3add(p, v3scale(ft, 1.0 / kn));
        }
        f = v3add(f, ft);
        F->f[b] = v3add(F->f[b], f);
        if (is_load(w, b))
            F->tau[b] = v3add(F->tau[b], v3cross(r, f));
        support += fn * n.z;
        if (commit) {
            bs->anchor[i] = anchor;
            bs->anchored[i] = 1;
        }
    }
    if (commit) {
        bs->n_contacts = np;
        bs->support_n = support;
    }
}

/* Mass of body b carried by each of the ropes whose bottom end is on it. */
static double bd_share(const world *w, int b)
{
    int n = w->n_support[b] > 0 ? w->n_support[b] : 1;
    return w->def.bodies[b].mass_kg / (double)n;
}

/* The forces at the current positions; the contacts use the candidate lists w->cand. */
static void eval_forces(world *w, const sim_kin *k, double t, forces *F, int commit)
{
    const scenario *s = &w->def;
    memset(F, 0, sizeof *F);
    vec3 wind;
    sim_dyn_wind(&w->st.wind, t, &wind);
    for (int b = 0; b < s->n_bodies; b++) {
        const body_def *bd = &s->bodies[b];
        const body_state *bs = &w->st.body[b];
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
        add_contacts(w, b, &w->cand[b], F, commit);
    }
    for (int r = 0; r < s->n_ropes; r++) {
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
            /* Pendulum damping across the rope, shared among the ropes that hold the body.
             * As in seed 000 the swing is measured in the frame of the crane member that
             * carries the rope (the slewing jib), so steady slewing is not damped. */
            vec3 vswing = vrel;
            if (rd->top.kind == END_TIP)
                vswing = v3add(vswing, v3cross(k->tipw[rd->top.a][rd->top.b], v3sub(pb, pt)));
            vec3 vperp = v3madd(vswing, u, -v3dot(vswing, u));
            if (rd->bottom.kind == END_BODY && s->sway_damping_ratio > 0) {
                int bb = rd->bottom.a;
                double share = bd_share(w, bb);
                double cs_ = 2.0 * s->sway_damping_ratio * sqrt(s->gravity / l) * share;
                f = v3madd(f, vperp, cs_);
            }
            if (rd->bottom.kind == END_BODY) {
                int bb = rd->bottom.a;
                F->f[bb] = v3add(F->f[bb], f);
                if (is_load(w, bb))
                    F->tau[bb] = v3add(F->tau[bb], v3cross(v3sub(pb, w->st.body[bb].x), f));
            }
            if (rd->top.kind == END_BODY) {
                int bt = rd->top.a;
                F->f[bt] = v3sub(F->f[bt], f);
                if (is_load(w, bt))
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
}

void sim_dyn_substep(world *w, const sim_kin *k0, const sim_kin *k1, double h)
{
    const scenario *s = &w->def;
    for (int b = 0; b < s->n_bodies; b++)
        body_candidates(w, b, 0.5 + v3len(w->st.body[b].v) * h, &w->cand[b]);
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
        double im = w->inv_mass[b];
        bs->v = v3madd(bs->v, F.f[b], 0.5 * h * im);
        bs->x = v3madd(bs->x, bs->v, h);
        if (is_load(w, b)) {
            Lh[b] = v3madd(inertia_apply(w, b, bs->w), F.tau[b], 0.5 * h);
            bs->w = inv_inertia_apply(w, b, Lh[b]);
            double wl = v3len(bs->w);
            if (wl > 1e-15)
                bs->q = qnorm(qmul(qaxis(bs->w, wl * h), bs->q));
        }
    }
    eval_forces(w, k1, w->st.t + h, &F, 1);
    w->st.forces_valid = 1;
    for (int b = 0; b < s->n_bodies; b++) {
        body_state *bs = &w->st.body[b];
        bs->f = F.f[b];
        bs->tau = F.tau[b];
        bs->v = v3madd(bs->v, F.f[b], 0.5 * h * w->inv_mass[b]);
        if (is_load(w, b)) {
            vec3 L = v3madd(Lh[b], F.tau[b], 0.5 * h);
            bs->w = inv_inertia_apply(w, b, L);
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
        double margin = 0.05 + 2.0 * v3len(bs->v) * dt;
        vec3 ext = v3add(body_extent(w, b), v3(margin, margin, margin));
        int near = bs->support_n > 0 || bs->x.z - ext.z <= s->ground_z;
        if (!near)
            sim_grid_query(&w->grid, v3sub(bs->x, ext), v3add(bs->x, ext), cand_any, &near);
        om2[b] = near ? 16.0 * CONTACT_OMEGA * CONTACT_OMEGA : 0.0;
    }
    /* Each rope adds to the bound of the bodies at its ends: k times the inverse effective
     * mass of the attachment point along the rope (1/m + (r x u) I^-1 (r x u)), plus the
     * coupling term k sqrt(e_i e_j) when both ends are bodies (Gershgorin on the mass-
     * normalised stiffness). */
    for (int r = 0; r < s->n_ropes; r++) {
        const rope_def *rd = &s->ropes[r];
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

/* Smallest gap between a body and the ground or any support below it (m). */
static double body_gap(world *w, int b)
{
    vec3 pts[8];
    double radius;
    int np = body_points(w, b, pts, &radius);
    /* The body's own list: every substep fills it afresh before it is used. */
    sim_cand_list *cl = &w->cand[b];
    body_candidates(w, b, 0.1, cl);
    const body_state *bs = &w->st.body[b];
    double gap = INFINITY;
    for (int i = 0; i < np; i++) {
        vec3 p = is_load(w, b) ? v3add(bs->x, qrot(bs->q, pts[i])) : bs->x;
        gap = fmin(gap, p.z - radius - w->def.ground_z);
        for (int c = 0; c < cl->n; c++) {
            vec3 n;
            int oi = cl->idx[c];
            double pen =
                obstacle_penetration(&w->def.obstacles[oi], w->grid.cs[2 * oi],
                                     w->grid.cs[2 * oi + 1], v3sub(p, v3(0, 0, 0.02)), radius, &n);
            if (pen > 0)
                gap = fmin(gap, 0.0);
        }
    }
    return gap;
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
    int active[SIM_MAX_ROPES];
    for (int r = 0; r < n; r++)
        active[r] = len[r] > 1e-6;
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
            for (int j = 0; j < m; j++) {
                const rope_def *rj = &s->ropes[idx[j]];
                double aij = 0;
                /* Unit tension in rope j pulls its bottom body along +u_j and its top
                 * body along -u_j; measure the effect on rope i's ends. */
                const rope_end *ei[2] = {&ri->top, &ri->bottom};
                vec3 epi[2] = {pt[idx[i]], pb[idx[i]]};
                double sgn_i[2] = {1, -1};
                const rope_end *ej[2] = {&rj->top, &rj->bottom};
                vec3 epj[2] = {pt[idx[j]], pb[idx[j]]};
                double sgn_j[2] = {-1, 1};
                for (int a = 0; a < 2; a++) {
                    if (ei[a]->kind != END_BODY || fixed[ei[a]->a])
                        continue;
                    for (int c = 0; c < 2; c++) {
                        if (ej[c]->kind != END_BODY || ej[c]->a != ei[a]->a)
                            continue;
                        int b = ei[a]->a;
                        vec3 f = v3scale(u[idx[j]], sgn_j[c]);
                        vec3 acc_b = v3scale(f, w->inv_mass[b]);
                        if (is_load(w, b)) {
                            vec3 rj_ = v3sub(epj[c], w->st.body[b].x);
                            vec3 alpha = inv_inertia_apply(w, b, v3cross(rj_, f));
                            vec3 ri_ = v3sub(epi[a], w->st.body[b].x);
                            acc_b = v3add(acc_b, v3cross(alpha, ri_));
                        }
                        aij += sgn_i[a] * v3dot(u[idx[i]], acc_b);
                    }
                }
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
        w->st.rope[r].tension_n = active[r] ? T[r] : 0;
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
        if (st > 0)
            e += 0.5 * sim_dyn_rope_keff(w, r) * st * st;
    }
    return e;
}
