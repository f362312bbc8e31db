/*
 * scenario_check.c: the loaded scenario against physics. Each field may be well formed and
 * in range while the whole is a site no crane could ever work: a load whose inertia no mass
 * in its box can have, a body that starts inside an obstacle or under the ground, a hook
 * below the load it carries, a target the load can never reach. Such a scenario is refused
 * before a session starts, with the path of the value to fix, rather than left to explode
 * or to never complete.
 *
 * Every rule refuses only what is certainly wrong: the limits carry margins for rounded
 * data, the contact model's sink (about 3 mm) and rope stretch, so a scenario that any
 * real site could be passes.
 */
#include "scenario_local.h"

#include <stdio.h>
#include <stdlib.h>

/* Inertia given to three significant digits is off by 0.05 %; a body's moments are off
 * by more than this share only when they describe no body at all. */
#define INERTIA_SLACK 0.01
/* How far a body may start inside an obstacle or below the ground: rounded positions,
 * a load set down on its support, the contact springs' sink. */
#define PENETRATION_SLACK_M 0.05
/* How low a resting load's centre of mass can be below half its smallest size above the
 * ground: the contact sink on its corners (g / 60^2 per corner share), with room. */
#define REST_SINK_M 0.02
/* Rope lengths in the reach bound: a line stretches by its static strain under the weight
 * of the whole site times this factor, and by at least REACH_MIN_STRAIN, plus a margin. */
#define REACH_LOAD_FACTOR 10.0
#define REACH_MIN_STRAIN 0.1
#define REACH_MARGIN_M 1.0

/* Principal moments: each at most the sum of the other two (a body's mass lies off every
 * axis it turns about), and at most what the load's box allows when all of its mass sits
 * in the corners, m (b^2 + c^2) / 4 for the moment about the axis of size a. */
static int check_inertia(ld_ctx *c, const scenario *s, int b)
{
    const body_def *bd = &s->bodies[b];
    const double I[3] = {bd->inertia.x, bd->inertia.y, bd->inertia.z};
    const double h[3] = {bd->half.x, bd->half.y, bd->half.z};
    static const char *const axis[3] = {"Ixx", "Iyy", "Izz"};
    char p[PATH_LEN];
    for (int k = 0; k < 3; k++) {
        int i = (k + 1) % 3, j = (k + 2) % 3;
        double box = bd->mass_kg * (h[i] * h[i] + h[j] * h[j]);
        scenario_site_body_path(p, s, b);
        scenario_read_path_key(p, p, "inertia_kg_m2");
        scenario_read_path_idx(p, p, k);
        if (I[k] > (I[i] + I[j]) * (1.0 + INERTIA_SLACK))
            return scenario_read_fail(c, SIM_ESCHEMA, p,
                                      "%s = %g kg m^2 is more than %s + %s = %g: no body has "
                                      "principal moments like these",
                                      axis[k], I[k], axis[i], axis[j], I[i] + I[j]);
        if (I[k] > box * (1.0 + INERTIA_SLACK))
            return scenario_read_fail(c, SIM_ESCHEMA, p,
                                      "%s = %g kg m^2, but %g kg inside the %g x %g x %g m box "
                                      "reach at most %g (all of it in the corners)",
                                      axis[k], I[k], bd->mass_kg, 2 * h[0], 2 * h[1], 2 * h[2],
                                      box);
    }
    return 0;
}

static quat body_orientation(const body_def *bd)
{
    return qmul(qyaw(bd->yaw), qmul(qaxis(v3(0, 1, 0), bd->pitch), qaxis(v3(1, 0, 0), bd->roll)));
}

/* Half the body's height as it starts (a hook block is a sphere). */
static double body_half_height(const body_def *bd)
{
    if (bd->kind == BODY_HOOK)
        return bd->half.x;
    quat q = body_orientation(bd);
    vec3 ax = qrot(q, v3(1, 0, 0)), ay = qrot(q, v3(0, 1, 0)), az = qrot(q, v3(0, 0, 1));
    return fabs(ax.z) * bd->half.x + fabs(ay.z) * bd->half.y + fabs(az.z) * bd->half.z;
}

/* A body's box less PENETRATION_SLACK_M on every side (never below a tenth of its size):
 * if even that overlaps an obstacle, the body starts inside it. */
static int check_start_position(ld_ctx *c, const scenario *s, int b)
{
    const body_def *bd = &s->bodies[b];
    char p[PATH_LEN];
    scenario_site_body_path(p, s, b);
    scenario_read_path_key(p, p, "position");
    double bottom = bd->position.z - body_half_height(bd);
    if (bottom < s->ground_z - PENETRATION_SLACK_M)
        return scenario_read_fail(c, SIM_ESCHEMA, p,
                                  "'%s' starts %.3f m into the ground (its lowest point at "
                                  "z = %g, the ground at %g)",
                                  bd->id, s->ground_z - bottom, bottom, s->ground_z);
    body_def core = *bd;
    const double *hf[3] = {&bd->half.x, &bd->half.y, &bd->half.z};
    double *hc[3] = {&core.half.x, &core.half.y, &core.half.z};
    for (int k = 0; k < 3; k++) {
        *hc[k] = *hf[k] - PENETRATION_SLACK_M;
        if (*hc[k] < 0.1 * *hf[k])
            *hc[k] = 0.1 * *hf[k];
    }
    sim_obb box = sim_collision_body_box(&core, bd->position, body_orientation(bd));
    for (int i = 0; i < s->n_obstacles; i++) {
        sim_obb ob = sim_collision_obstacle_box(&s->obstacles[i]);
        if (sim_collision_overlap(&box, &ob))
            return scenario_read_fail(
                c, SIM_ESCHEMA, p,
                "'%s' starts inside %s '%s' (/obstacles/%d), more than "
                "%g m deep",
                bd->id, s->obstacles[i].kind == OBST_SUPPORT ? "support" : "structure",
                s->obstacles[i].id, i, PENETRATION_SLACK_M);
    }
    return 0;
}

/* A body hangs under what carries it: the top end of a rope between two bodies (the hook,
 * or a spreader beam) may not start below the centre of mass of the body at its bottom. */
static int check_hangs_below(ld_ctx *c, const scenario *s, int r)
{
    const rope_def *rd = &s->ropes[r];
    if (rd->top.kind != END_BODY || rd->bottom.kind != END_BODY)
        return 0;
    const body_def *top = &s->bodies[rd->top.a], *bot = &s->bodies[rd->bottom.a];
    if (!(top->position.z < bot->position.z))
        return 0;
    char p[PATH_LEN];
    scenario_site_body_path(p, s, rd->top.a);
    scenario_read_path_key(p, p, "position");
    return scenario_read_fail(c, SIM_ESCHEMA, p,
                              "%s '%s' starts %.3f m below the centre of mass of %s '%s' that "
                              "it carries by /ropes/%d: a load hangs under %s",
                              top->kind == BODY_HOOK ? "hook" : "load", top->id,
                              bot->position.z - top->position.z,
                              bot->kind == BODY_HOOK ? "hook" : "load", bot->id, r,
                              top->kind == BODY_HOOK ? "its hook" : "what carries it");
}

/* How far any tip of a crane can be from the crane's position: the base offset, each DH
 * link's a and its largest |d|, and the farthest tip offset, plus what the deck's heave
 * and roll and pitch (an arc no longer than angle x radius) add. */
static double crane_reach(const scenario *s, const crane_def *cd)
{
    double r = v3len(cd->base_offset), tip = 0;
    for (int i = 0; i < cd->n_axes; i++) {
        const axis_def *ax = &cd->axes[i];
        if (!sim_axis_is_dh(ax->kind))
            break;
        double d = fabs(ax->d);
        if (ax->kind == AXIS_PRISMATIC)
            d = fmax(fabs(ax->d + ax->q_min), fabs(ax->d + ax->q_max));
        r += fabs(ax->a) + d;
    }
    for (int t = 0; t < cd->n_tips; t++)
        tip = fmax(tip, v3len(cd->tips[t].offset));
    r += tip;
    if (cd->on_deck && s->deck.enabled) {
        double arm = v3len(v3sub(cd->position, s->deck.origin)) + r;
        r += s->deck.heave_amp_m + arm * (s->deck.roll_amp_rad + s->deck.pitch_amp_rad);
    }
    return r;
}

/* The longest a rope can get: its longest unstretched length (a hoist's q_max) stretched
 * far beyond what the weight of the whole site could do to it. */
static double rope_reach(const scenario *s, const rope_def *rd)
{
    double l0 = rd->length0, weight = 0;
    if (rd->kind == ROPE_HOIST)
        l0 = fmax(l0, s->cranes[rd->crane].axes[rd->hoist_axis].q_max);
    for (int b = 0; b < s->n_bodies; b++)
        weight += s->bodies[b].mass_kg * s->gravity;
    double nea = (double)(rd->falls > 0 ? rd->falls : 1) * rd->ea_n;
    double strain = nea > 0 ? REACH_LOAD_FACTOR * weight / nea : INFINITY;
    return l0 * (1.0 + fmax(strain, REACH_MIN_STRAIN)) + REACH_MARGIN_M;
}

/* A target is out of reach when its load hangs from a crane (through any chain of ropes
 * and bodies) and the target is farther from that crane than the crane's reach plus the
 * longest that chain can be. The ropes are always there, so every crane a load hangs from
 * bounds where it can go. A load that hangs from no crane is not checked. */
static int check_reach(ld_ctx *c, const scenario *s, int t)
{
    const target_def *td = &s->targets[t];
    for (int ci = 0; ci < s->n_cranes; ci++) {
        const crane_def *cd = &s->cranes[ci];
        double dist[SIM_MAX_BODIES]; /* bound on |body centre - crane position| */
        for (int b = 0; b < s->n_bodies; b++)
            dist[b] = INFINITY;
        /* Bellman-Ford over the ropes: at most n_bodies rounds settle every body. */
        for (int round = 0; round < s->n_bodies; round++)
            for (int r = 0; r < s->n_ropes; r++) {
                const rope_def *rd = &s->ropes[r];
                double len = rope_reach(s, rd);
                const rope_end *e[2] = {&rd->top, &rd->bottom};
                for (int k = 0; k < 2; k++) {
                    const rope_end *from = e[k], *to = e[1 - k];
                    if (to->kind != END_BODY)
                        continue;
                    double d0;
                    if (from->kind == END_TIP)
                        d0 = from->a == ci ? crane_reach(s, cd) : INFINITY;
                    else
                        d0 = dist[from->a] + v3len(from->point);
                    double d = d0 + len + v3len(to->point);
                    if (d < dist[to->a])
                        dist[to->a] = d;
                }
            }
        double away = v3len(v3sub(td->position, cd->position));
        double slack = td->pos_tol_m * sqrt(2.0);
        if (isfinite(dist[td->load]) && away - slack > dist[td->load]) {
            char p[PATH_LEN];
            snprintf(p, sizeof p, "/targets/%d/position", t);
            return scenario_read_fail(c, SIM_ESCHEMA, p,
                                      "out of reach: load '%s' hangs from crane '%s', whose "
                                      "tips, ropes and rigging reach at most %.1f m from its "
                                      "position, and the target is %.1f m from it",
                                      s->bodies[td->load].id, cd->id, dist[td->load], away);
        }
    }
    return 0;
}

/* A resting load's centre of mass is at least half its smallest size above the ground; a
 * target lower than that by more than its tolerance can never be met. */
static int check_target_height(ld_ctx *c, const scenario *s, int t)
{
    const target_def *td = &s->targets[t];
    const body_def *bd = &s->bodies[td->load];
    double lowest = s->ground_z + fmin(bd->half.x, fmin(bd->half.y, bd->half.z)) - REST_SINK_M;
    if (!(td->position.z + td->pos_tol_m < lowest))
        return 0;
    char p[PATH_LEN];
    snprintf(p, sizeof p, "/targets/%d/position", t);
    if (td->position.z < s->ground_z)
        return scenario_read_fail(c, SIM_ESCHEMA, p,
                                  "z = %g is below the ground (z = %g): load '%s' can never "
                                  "get there",
                                  td->position.z, s->ground_z, bd->id);
    return scenario_read_fail(c, SIM_ESCHEMA, p,
                              "z = %g is too low: resting on the ground (z = %g), load '%s' has "
                              "its centre of mass at z >= %.3f, more than tolerance_m %g above it",
                              td->position.z, s->ground_z, bd->id, lowest, td->pos_tol_m);
}

/* ------------------------------------------------------------------------------------------
 * Built-in limits that a step could reach. A world never cuts a list short in silence: what
 * could overflow is bounded here, from the geometry, and a scenario that could pass a bound
 * is refused with the path of what makes it so.
 *
 * Solids that touch one solid of bounding radius r at once all lie within 2 r of each other,
 * so the obstacles one body or part can touch at once are at most, over every obstacle o,
 * the obstacles whose world boxes are within 2 r of o's (o included).
 */
typedef struct {
    vec3 lo, hi;
} aabb;

static aabb obstacle_aabb(const scenario *s, const obstacle_def *o)
{
    /* One on the moving deck by the box it sweeps, so the bound holds at every time. */
    double cy = fabs(cos(o->yaw)), sy = fabs(sin(o->yaw));
    vec3 e = v3add(v3(cy * o->half.x + sy * o->half.y, sy * o->half.x + cy * o->half.y, o->half.z),
                   sim_kin_deck_reach(s, o));
    aabb a = {v3sub(o->center, e), v3add(o->center, e)};
    return a;
}

static double aabb_gap(const aabb *a, const aabb *b)
{
    double g = 0;
    g = fmax(g, fmax(a->lo.x - b->hi.x, b->lo.x - a->hi.x));
    g = fmax(g, fmax(a->lo.y - b->hi.y, b->lo.y - a->hi.y));
    g = fmax(g, fmax(a->lo.z - b->hi.z, b->lo.z - a->hi.z));
    return g;
}

/* For n solids of bounding radius r[e], touching obstacles of the kinds in mask[e]
 * (1 << kind): the most such obstacles each can touch at once, into bound[e], and an obstacle
 * of that cluster, into which[e]. Obstacles sorted by their boxes' low x are scanned forward
 * only as far as the largest 2 r reaches, so a sparse site costs little more than its size. */
static int touch_bounds(const scenario *s, const aabb *box, int n, const double *r,
                        const unsigned *mask, int *bound, int *which)
{
    int no = s->n_obstacles;
    int *ord = malloc(sizeof(int) * (size_t)(no + 1));
    int *cnt = calloc((size_t)n * (size_t)(no + 1), sizeof(int));
    if (!ord || !cnt) {
        free(ord);
        free(cnt);
        return SIM_ENOMEM;
    }
    double rmax = 0;
    for (int e = 0; e < n; e++)
        rmax = fmax(rmax, r[e]);
    for (int o = 0; o < no; o++) {
        ord[o] = o;
        for (int e = 0; e < n; e++)
            if (mask[e] & (1u << s->obstacles[o].kind))
                cnt[e * no + o] = 1;
    }
    for (int i = 1; i < no; i++) { /* insertion sort: stable, no callback */
        int v = ord[i], j = i - 1;
        while (j >= 0 && box[ord[j]].lo.x > box[v].lo.x) {
            ord[j + 1] = ord[j];
            j--;
        }
        ord[j + 1] = v;
    }
    for (int i = 0; i < no; i++) {
        int o = ord[i];
        for (int k = i + 1; k < no && box[ord[k]].lo.x - box[o].hi.x <= 2.0 * rmax; k++) {
            int j = ord[k];
            double g = aabb_gap(&box[o], &box[j]);
            if (g > 2.0 * rmax)
                continue;
            unsigned ko = 1u << s->obstacles[o].kind, kj = 1u << s->obstacles[j].kind;
            for (int e = 0; e < n; e++)
                if ((mask[e] & ko) && (mask[e] & kj) && g <= 2.0 * r[e]) {
                    cnt[e * no + o]++;
                    cnt[e * no + j]++;
                }
        }
    }
    for (int e = 0; e < n; e++) {
        bound[e] = 0;
        which[e] = -1;
        for (int o = 0; o < no; o++)
            if (cnt[e * no + o] > bound[e]) {
                bound[e] = cnt[e * no + o];
                which[e] = o;
            }
    }
    free(ord);
    free(cnt);
    return 0;
}

static double body_radius(const body_def *bd)
{
    return bd->kind == BODY_HOOK ? bd->half.x : v3len(bd->half);
}

static int check_limits(ld_ctx *c, const scenario *s)
{
    const unsigned SUP = 1u << OBST_SUPPORT, STR = 1u << OBST_STRUCTURE;
    /* The solids whose touches are bounded: per body its supports (friction anchors) and the
     * obstacles it collides with (a hook: all; a load rests on supports without a collision);
     * per crane part (tracks excepted) the structures. */
    enum { MAXE = 2 * SIM_MAX_BODIES + SIM_MAX_CRANES * SIM_MAX_PARTS };
    double r[MAXE];
    unsigned mask[MAXE];
    int bound[MAXE], which[MAXE], n = 0;
    for (int b = 0; b < s->n_bodies; b++) {
        const body_def *bd = &s->bodies[b];
        r[n] = r[n + 1] = body_radius(bd);
        mask[n] = SUP;
        mask[n + 1] = bd->kind == BODY_HOOK ? SUP | STR : STR;
        n += 2;
    }
    int parts = 0;
    for (int k = 0; k < s->n_cranes; k++)
        for (int q = 0; q < s->cranes[k].n_parts; q++) {
            parts++;
            r[n] = v3len(s->cranes[k].parts[q].half);
            mask[n++] = s->cranes[k].parts[q].kind == PART_TRACKS ? 0 : STR;
        }
    aabb *box = malloc(sizeof(aabb) * (size_t)(s->n_obstacles + 1));
    if (!box)
        return scenario_read_fail(c, SIM_ENOMEM, "", "out of memory");
    for (int o = 0; o < s->n_obstacles; o++)
        box[o] = obstacle_aabb(s, &s->obstacles[o]);
    int rc = touch_bounds(s, box, n, r, mask, bound, which);
    free(box);
    if (rc != 0)
        return scenario_read_fail(c, rc, "", "out of memory");
    char p[PATH_LEN];
    /* The collision pairs (collision.c): each body against the obstacles it may collide with,
     * the ground, every crane part and the later bodies; each crane part against the
     * structures and the parts of the later cranes. */
    int pairs = 0, worst = 0;
    char worst_path[PATH_LEN] = "";
    for (int b = 0; b < s->n_bodies; b++) {
        const body_def *bd = &s->bodies[b];
        /* Friction anchors: SIM_CONTACT_PER_PAIR per support and the ground for a load, one
         * each for a hook's sphere. */
        int sup = bound[2 * b];
        int per = bd->kind == BODY_LOAD ? SIM_CONTACT_PER_PAIR : 1;
        if (per * (sup + 1) > SIM_MAX_CONTACTS) {
            scenario_site_body_path(p, s, b);
            return scenario_read_fail(
                c, SIM_ELIMIT, p,
                "'%s' could rest on %d supports at once (around '%s') and the ground: %d "
                "contact points, more than the %d friction anchors a body has",
                bd->id, sup, s->obstacles[which[2 * b]].id, per * (sup + 1), SIM_MAX_CONTACTS);
        }
        int nb = bound[2 * b + 1] + 1 + parts + (s->n_bodies - 1 - b);
        pairs += nb;
        if (nb > worst) {
            worst = nb;
            scenario_site_body_path(worst_path, s, b);
        }
    }
    int e = 2 * s->n_bodies;
    for (int k = 0; k < s->n_cranes; k++) {
        const crane_def *cd = &s->cranes[k];
        int later = 0;
        for (int k2 = k + 1; k2 < s->n_cranes; k2++)
            later += s->cranes[k2].n_parts;
        int nk = 0;
        for (int q = 0; q < cd->n_parts; q++, e++)
            if (cd->parts[q].kind != PART_TRACKS)
                nk += bound[e] + later;
        pairs += nk;
        if (nk > worst) {
            worst = nk;
            snprintf(worst_path, sizeof worst_path, "/cranes/%d", k);
        }
    }
    if (pairs > SIM_MAX_PAIRS)
        return scenario_read_fail(c, SIM_ELIMIT, worst_path,
                                  "up to %d collision pairs could touch at once (%d of them "
                                  "here), more than the %d a world keeps",
                                  pairs, worst, SIM_MAX_PAIRS);
    /* With the pairs bounded, so are the events of a step (see SIM_MAX_EVENTS). */
    int axes = 0;
    for (int k = 0; k < s->n_cranes; k++)
        axes += s->cranes[k].n_axes;
    if (2 * pairs + 3 * s->n_cranes + s->n_targets + axes > SIM_MAX_EVENTS)
        return scenario_read_fail(c, SIM_ELIMIT, "", "a step could report more than %d events",
                                  SIM_MAX_EVENTS);
    return 0;
}

int scenario_check_physics(ld_ctx *c, const scenario *s)
{
    TRY(check_limits(c, s));
    for (int b = 0; b < s->n_bodies; b++) {
        if (s->bodies[b].kind == BODY_LOAD)
            TRY(check_inertia(c, s, b));
        TRY(check_start_position(c, s, b));
    }
    for (int r = 0; r < s->n_ropes; r++)
        TRY(check_hangs_below(c, s, r));
    for (int t = 0; t < s->n_targets; t++) {
        TRY(check_target_height(c, s, t));
        TRY(check_reach(c, s, t));
    }
    return 0;
}
