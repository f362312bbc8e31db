/*
 * scenario_site.c: what is on the site. The ground (/site), the moving deck, the hook
 * blocks and loads (bodies, hooks first), the ropes and sling legs between crane tips and
 * bodies, the obstacles (structures and supports), the targets of the lift and the signal
 * persons' vantage points. Once everything is read, the ids are checked across kinds and
 * the ropes get their default lengths from the initial geometry.
 */
#include "scenario_local.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const ROPE_NAMES[] = {"hoist", "sling", NULL};
static const char *const OBST_NAMES[] = {"structure", "support", NULL};

/* What hooks and loads both have: the initial pose, drag (default drag_cd: a hook block is
 * rounder than a box) and friction. */
static int load_pose_and_surface(ld_ctx *c, const cJSON *o, const char *path, body_def *b,
                                 double drag_cd)
{
    double yaw = 0;
    TRY(scenario_read_vec3(c, o, path, "position", 1, &b->position, 0));
    TRY(scenario_read_num(c, o, path, "yaw_deg", 0, &yaw));
    b->yaw = yaw * SIM_DEG;
    b->drag_cd = drag_cd;
    TRY(scenario_read_nonneg(c, o, path, "drag_cd", 0, &b->drag_cd, 10.0));
    b->friction = 0.5;
    return scenario_read_nonneg(c, o, path, "friction", 0, &b->friction, 5.0);
}

/* The readers of one entry each, as scenario_read_entries() calls them: entry i of its
 * section at path. */
static int load_hook(ld_ctx *c, const cJSON *o, const char *path, scenario *s, int i, void *extra)
{
    body_def *b = &s->bodies[i];
    double block = 0, r = 0.3;
    (void)extra;
    TRY(scenario_read_object(c, o, path, KEYS_HOOK));
    TRY(scenario_read_id(c, o, path, "id", 1, b->id));
    b->kind = BODY_HOOK;
    TRY(scenario_read_crane_ref(c, o, path, "crane", s, &b->crane));
    TRY(scenario_read_pos(c, o, path, "mass_kg", 1, &block, MASS_MAX));
    TRY(scenario_read_nonneg(c, o, path, "rigging_mass_kg", 0, &b->rigging_mass_kg, MASS_MAX));
    b->mass_kg = block + b->rigging_mass_kg;
    TRY(scenario_read_pos(c, o, path, "radius_m", 0, &r, 10.0));
    b->half = v3(r, r, r);
    b->inertia = v3(0.4 * block * r * r, 0.4 * block * r * r, 0.4 * block * r * r);
    TRY(load_pose_and_surface(c, o, path, b, 1.0));
    b->rotator_axis = -1;
    if (scenario_read_field(o, "rotator")) {
        char p[PATH_LEN];
        const crane_def *cd = &s->cranes[b->crane];
        TRY(scenario_read_axis_ref(c, o, path, "rotator", cd, &b->rotator_axis));
        scenario_read_path_key(p, path, "rotator");
        if (cd->axes[b->rotator_axis].kind != AXIS_ROTATOR)
            return scenario_read_fail(c, SIM_ESCHEMA, p, "'%s' is not a rotator axis",
                                      cd->axes[b->rotator_axis].id);
    }
    b->rotator_torque_nm = 0;
    TRY(scenario_read_pos(c, o, path, "rotator_torque_nm", 0, &b->rotator_torque_nm, 1e9));
    return 0;
}

static int load_load(ld_ctx *c, const cJSON *o, const char *path, scenario *s, int i, void *extra)
{
    body_def *b = &s->bodies[s->n_bodies]; /* the next body: the loads follow the hooks */
    vec3 size = v3(0, 0, 0);
    (void)i;
    (void)extra;
    TRY(scenario_read_object(c, o, path, KEYS_LOAD));
    TRY(scenario_read_id(c, o, path, "id", 1, b->id));
    b->kind = BODY_LOAD;
    b->crane = -1;
    b->rotator_axis = -1;
    TRY(scenario_read_pos(c, o, path, "mass_kg", 1, &b->mass_kg, MASS_MAX));
    TRY(scenario_read_vec3(c, o, path, "size", 1, &size, 1));
    b->half = v3scale(size, 0.5);
    /* Solid box unless given: a lift engineer's module is rarely uniform, so allow it. */
    b->inertia = v3(b->mass_kg / 12.0 * (size.y * size.y + size.z * size.z),
                    b->mass_kg / 12.0 * (size.x * size.x + size.z * size.z),
                    b->mass_kg / 12.0 * (size.x * size.x + size.y * size.y));
    TRY(scenario_read_vec3(c, o, path, "inertia_kg_m2", 0, &b->inertia, 1));
    return load_pose_and_surface(c, o, path, b, 1.2);
}

static int load_end(ld_ctx *c, const cJSON *o, const char *path, const scenario *s, rope_end *e)
{
    TRY(scenario_read_object(c, o, path, KEYS_END));
    if (scenario_read_field(o, "crane")) {
        char p[PATH_LEN], id[SIM_ID_LEN] = "";
        if (scenario_read_field(o, "body") || scenario_read_field(o, "point"))
            return scenario_read_fail(c, SIM_ESCHEMA, path,
                                      "an end is either {crane, tip} or "
                                      "{body, point}, not both");
        e->kind = END_TIP;
        TRY(scenario_read_crane_ref(c, o, path, "crane", s, &e->a));
        TRY(scenario_read_str(c, o, path, "tip", 1, id, sizeof id));
        scenario_read_path_key(p, path, "tip");
        e->b = -1;
        for (int i = 0; i < s->cranes[e->a].n_tips; i++)
            if (strcmp(s->cranes[e->a].tips[i].id, id) == 0)
                e->b = i;
        if (e->b < 0)
            return scenario_read_fail(c, SIM_ESCHEMA, p, "no tip '%s' on crane '%s'", id,
                                      s->cranes[e->a].id);
        e->point = v3(0, 0, 0);
        return 0;
    }
    if (scenario_read_field(o, "body")) {
        if (scenario_read_field(o, "tip"))
            return scenario_read_fail(c, SIM_ESCHEMA, path,
                                      "an end is either {crane, tip} or "
                                      "{body, point}, not both");
        e->kind = END_BODY;
        TRY(scenario_read_body_ref(c, o, path, "body", s, &e->a));
        e->b = -1;
        e->point = v3(0, 0, 0);
        return scenario_read_vec3(c, o, path, "point", 0, &e->point, 0);
    }
    return scenario_read_fail(c, SIM_ESCHEMA, path,
                              "expected {\"crane\": id, \"tip\": id} or "
                              "{\"body\": id, \"point\": [x, y, z]}");
}

static int load_rope(ld_ctx *c, const cJSON *o, const char *path, scenario *s, int i, void *extra)
{
    rope_def *r = &s->ropes[i];
    rope_extra *rx = (rope_extra *)extra + i;
    char p[PATH_LEN], tp[PATH_LEN], bp[PATH_LEN];
    int kind = 0, n_stiff = 0;
    TRY(scenario_read_object(c, o, path, KEYS_ROPE));
    TRY(scenario_read_id(c, o, path, "id", 1, r->id));
    TRY(scenario_read_enum(c, o, path, "kind", 1, &kind, ROPE_NAMES));
    r->kind = (rope_kind)kind;
    scenario_read_path_key(tp, path, "top");
    scenario_read_path_key(bp, path, "bottom");
    if (!scenario_read_field(o, "top"))
        return scenario_read_missing(c, tp);
    if (!scenario_read_field(o, "bottom"))
        return scenario_read_missing(c, bp);
    TRY(load_end(c, scenario_read_field(o, "top"), tp, s, &r->top));
    TRY(load_end(c, scenario_read_field(o, "bottom"), bp, s, &r->bottom));
    if (r->bottom.kind != END_BODY)
        return scenario_read_fail(c, SIM_ESCHEMA, bp,
                                  "the bottom of a rope hangs on a hook or load "
                                  "{\"body\": id}");
    if (r->top.kind == END_BODY && r->top.a == r->bottom.a)
        return scenario_read_fail(c, SIM_ESCHEMA, bp, "both ends are on '%s'",
                                  s->bodies[r->top.a].id);

    r->crane = r->top.kind == END_TIP ? r->top.a : -1;
    r->hoist_axis = -1;
    scenario_read_path_key(p, path, "hoist");
    if (r->kind == ROPE_HOIST) {
        if (r->top.kind != END_TIP)
            return scenario_read_fail(c, SIM_ESCHEMA, tp, "a hoist rope's top is a crane tip");
        if (!scenario_read_field(o, "hoist"))
            return scenario_read_missing(c, p);
        TRY(scenario_read_axis_ref(c, o, path, "hoist", &s->cranes[r->crane], &r->hoist_axis));
        if (s->cranes[r->crane].axes[r->hoist_axis].kind != AXIS_HOIST)
            return scenario_read_fail(c, SIM_ESCHEMA, p, "'%s' is not a hoist axis",
                                      s->cranes[r->crane].axes[r->hoist_axis].id);
    } else if (scenario_read_field(o, "hoist")) {
        return scenario_read_fail(c, SIM_ESCHEMA, p, "only a hoist rope is reeved on a hoist");
    }
    r->falls = 1;
    TRY(scenario_read_int(c, o, path, "falls", 0, &r->falls, 1, 64));

    /* Axial stiffness: exactly one of the three ways a lift engineer would state it. */
    n_stiff = (scenario_read_field(o, "diameter_m") != NULL) +
              (scenario_read_field(o, "ea_n") != NULL) +
              (scenario_read_field(o, "stiffness_n_per_m") != NULL);
    if (n_stiff != 1)
        return scenario_read_fail(c, SIM_ESCHEMA, path,
                                  "give exactly one of diameter_m, ea_n and "
                                  "stiffness_n_per_m (got %d)",
                                  n_stiff);
    if (!scenario_read_field(o, "diameter_m") &&
        (scenario_read_field(o, "modulus_pa") || scenario_read_field(o, "fill_factor"))) {
        scenario_read_path_key(p, path,
                               scenario_read_field(o, "modulus_pa") ? "modulus_pa" : "fill_factor");
        return scenario_read_fail(c, SIM_ESCHEMA, p, "applies only together with diameter_m");
    }
    if (scenario_read_field(o, "diameter_m")) {
        double d = 0, e = 1.0e11, f = 0.58;
        TRY(scenario_read_pos(c, o, path, "diameter_m", 1, &d, 1.0));
        TRY(scenario_read_pos(c, o, path, "modulus_pa", 0, &e, 1e13));
        TRY(scenario_read_range(c, o, path, "fill_factor", 0, &f, 0.0, 1, 1.0));
        /* DNV (seed 003 eq. 18-19): the metallic area is f times the full circle. */
        r->ea_n = e * f * M_PI * d * d / 4.0;
    }
    TRY(scenario_read_pos(c, o, path, "ea_n", 0, &r->ea_n, 1e13));
    rx->k_n_per_m = 0;
    TRY(scenario_read_pos(c, o, path, "stiffness_n_per_m", 0, &rx->k_n_per_m, 1e12));

    if (scenario_read_field(o, "damping_ratio") && scenario_read_field(o, "damping_ns_per_m"))
        return scenario_read_fail(c, SIM_ESCHEMA, path,
                                  "give damping_ratio or damping_ns_per_m, not both");
    r->damping_ratio = 0.05;
    TRY(scenario_read_nonneg(c, o, path, "damping_ratio", 0, &r->damping_ratio, 10.0));
    r->damping_ns_per_m = 0;
    TRY(scenario_read_nonneg(c, o, path, "damping_ns_per_m", 0, &r->damping_ns_per_m, 1e10));
    if (r->damping_ns_per_m > 0)
        r->damping_ratio = 0;
    rx->has_length = scenario_read_field(o, "length_m") != NULL;
    TRY(scenario_read_pos(c, o, path, "length_m", 0, &r->length0, COORD_MAX));
    TRY(scenario_read_nonneg(c, o, path, "mbl_n", 0, &r->mbl_n, 1e10));
    static const char *const RIG_NAMES[] = {"fixed", "hooked", "unhooked", NULL};
    r->rigging = RIG_FIXED;
    TRY(scenario_read_enum(c, o, path, "rigging", 0, &r->rigging, RIG_NAMES));
    if (r->rigging != RIG_FIXED) {
        scenario_read_path_key(p, path, "rigging");
        if (r->kind != ROPE_SLING || r->top.kind != END_BODY ||
            s->bodies[r->top.a].kind != BODY_HOOK || r->bottom.kind != END_BODY ||
            s->bodies[r->bottom.a].kind != BODY_LOAD)
            return scenario_read_fail(c, SIM_ESCHEMA, p,
                                      "only a sling from a hook block to a load is rigged");
        if (r->rigging == RIG_UNHOOKED && !rx->has_length)
            return scenario_read_fail(c, SIM_ESCHEMA, p,
                                      "an unhooked sling needs its length_m (its ends are "
                                      "apart)");
    }
    return scenario_read_unique_id(c, "/ropes", s->ropes[0].id, sizeof s->ropes[0], i);
}

static int load_obstacle(ld_ctx *c, const cJSON *o, const char *path, scenario *s, int i,
                         void *extra)
{
    obstacle_def *ob = &s->obstacles[i];
    vec3 size = v3(0, 0, 0), at = v3(0, 0, 0);
    double yaw = 0;
    int kind = 0;
    TRY(scenario_read_object(c, o, path, KEYS_OBST));
    TRY(scenario_read_id(c, o, path, "id", 1, ob->id));
    TRY(scenario_read_enum(c, o, path, "kind", 1, &kind, OBST_NAMES));
    ob->kind = (obstacle_kind)kind;
    TRY(scenario_read_vec3(c, o, path, "size", 1, &size, 1));
    ob->half = v3scale(size, 0.5);
    if ((scenario_read_field(o, "center") != NULL) == (scenario_read_field(o, "position") != NULL))
        return scenario_read_fail(c, SIM_ESCHEMA, path,
                                  "give exactly one of center (box centre) and "
                                  "position (centre of the footprint on the ground)");
    if (scenario_read_field(o, "center")) {
        TRY(scenario_read_vec3(c, o, path, "center", 1, &ob->center, 0));
    } else {
        /* Buildings and trucks are surveyed by their footprint: stand the box on it. */
        TRY(scenario_read_vec3(c, o, path, "position", 1, &at, 0));
        ob->center = v3(at.x, at.y, at.z + ob->half.z);
    }
    TRY(scenario_read_num(c, o, path, "yaw_deg", 0, &yaw));
    ob->yaw = yaw * SIM_DEG;
    ob->on_deck = 0;
    TRY(scenario_read_bool(c, o, path, "on_deck", &ob->on_deck));
    (void)extra;
    if (ob->on_deck && !s->deck.enabled) {
        char q[PATH_LEN];
        scenario_read_path_key(q, path, "on_deck");
        return scenario_read_fail(c, SIM_ESCHEMA, q,
                                  "the obstacle is on a deck but the scenario has no /deck");
    }
    return 0;
}

static int load_target(ld_ctx *c, const cJSON *o, const char *path, scenario *s, int i, void *extra)
{
    target_def *t = &s->targets[i];
    double yaw = 0, tol_deg = 5.0;
    TRY(scenario_read_object(c, o, path, KEYS_TARGET));
    TRY(scenario_read_id(c, o, path, "id", 1, t->id));
    TRY(scenario_read_load_ref(c, o, path, "load", s, &t->load));
    TRY(scenario_read_vec3(c, o, path, "position", 1, &t->position, 0));
    TRY(scenario_read_num(c, o, path, "yaw_deg", 0, &yaw));
    t->yaw = yaw * SIM_DEG;
    TRY(scenario_read_pos(c, o, path, "tolerance_m", 1, &t->pos_tol_m, 100.0));
    TRY(scenario_read_range(c, o, path, "tolerance_deg", 0, &tol_deg, 0.0, 1, 180.0));
    t->yaw_tol_rad = tol_deg * SIM_DEG;
    t->settle_s = 1.0;
    TRY(scenario_read_nonneg(c, o, path, "settle_s", 0, &t->settle_s, 3600.0));
    t->on_deck = 0;
    TRY(scenario_read_bool(c, o, path, "on_deck", &t->on_deck));
    if (t->on_deck && !s->deck.enabled) {
        char q[PATH_LEN];
        scenario_read_path_key(q, path, "on_deck");
        return scenario_read_fail(c, SIM_ESCHEMA, q,
                                  "the target is on a deck but the scenario has no /deck");
    }
    (void)extra;
    return scenario_read_unique_id(c, "/targets", s->targets[0].id, sizeof s->targets[0], i);
}

static int load_vantage(ld_ctx *c, const cJSON *o, const char *path, scenario *s, int i,
                        void *extra)
{
    vantage_def *v = &s->vantages[i];
    char p[PATH_LEN];
    (void)extra;
    TRY(scenario_read_object(c, o, path, KEYS_VANTAGE));
    TRY(scenario_read_id(c, o, path, "id", 1, v->id));
    TRY(scenario_read_str(c, o, path, "role", 1, v->role, sizeof v->role));
    TRY(scenario_read_vec3(c, o, path, "position", 1, &v->position, 0));
    TRY(scenario_read_vec3(c, o, path, "look_at", 1, &v->look_at, 0));
    scenario_read_path_key(p, path, "look_at");
    if (v3len(v3sub(v->look_at, v->position)) < 1e-6)
        return scenario_read_fail(c, SIM_ESCHEMA, p, "look_at is the position itself");
    return scenario_read_unique_id(c, "/vantage_points", s->vantages[0].id, sizeof s->vantages[0],
                                   i);
}

static int load_deck(ld_ctx *c, const cJSON *o, const char *path, deck_def *d)
{
    double roll = 0, pitch = 0;
    TRY(scenario_read_object(c, o, path, KEYS_DECK));
    d->enabled = 1;
    d->heave_period_s = d->roll_period_s = d->pitch_period_s = 10.0;
    TRY(scenario_read_nonneg(c, o, path, "heave_amp_m", 0, &d->heave_amp_m, 20.0));
    TRY(scenario_read_pos(c, o, path, "heave_period_s", 0, &d->heave_period_s, 1000.0));
    TRY(scenario_read_nonneg(c, o, path, "roll_amp_deg", 0, &roll, 30.0));
    TRY(scenario_read_pos(c, o, path, "roll_period_s", 0, &d->roll_period_s, 1000.0));
    TRY(scenario_read_nonneg(c, o, path, "pitch_amp_deg", 0, &pitch, 30.0));
    TRY(scenario_read_pos(c, o, path, "pitch_period_s", 0, &d->pitch_period_s, 1000.0));
    TRY(scenario_read_vec3(c, o, path, "origin", 0, &d->origin, 0));
    d->roll_amp_rad = roll * SIM_DEG;
    d->pitch_amp_rad = pitch * SIM_DEG;
    return 0;
}

/* ------------------------------------------------------------------------------------------
 * The sections of the document that hold the site's contents, in the order scenario.c
 * reads them.
 */
void scenario_site_body_path(char *out, const scenario *s, int b)
{
    int n_hooks = 0;
    for (int i = 0; i < s->n_bodies; i++)
        n_hooks += s->bodies[i].kind == BODY_HOOK;
    if (b < n_hooks)
        scenario_read_path_idx(out, "/hooks", b);
    else
        scenario_read_path_idx(out, "/loads", b - n_hooks);
}

int scenario_site_read_ground(ld_ctx *c, const cJSON *root, scenario *s)
{
    const cJSON *sub;
    char sp[PATH_LEN];
    s->ground_friction = 0.6;
    TRY(scenario_read_sub(c, root, "", "site", KEYS_SITE, &sub, sp));
    if (sub) {
        TRY(scenario_read_range(c, sub, sp, "ground_z", 0, &s->ground_z, -COORD_MAX, 0, COORD_MAX));
        TRY(scenario_read_nonneg(c, sub, sp, "ground_friction", 0, &s->ground_friction, 5.0));
    }
    return 0;
}

int scenario_site_read_deck(ld_ctx *c, const cJSON *root, scenario *s)
{
    const cJSON *sub;
    char p[PATH_LEN], sp[PATH_LEN];
    s->deck.enabled = 0;
    TRY(scenario_read_sub(c, root, "", "deck", KEYS_DECK, &sub, sp));
    if (sub)
        TRY(load_deck(c, sub, sp, &s->deck));
    for (int i = 0; i < s->n_cranes; i++)
        if (s->cranes[i].on_deck && !s->deck.enabled) {
            snprintf(p, sizeof p, "/cranes/%d/on_deck", i);
            return scenario_read_fail(c, SIM_ESCHEMA, p,
                                      "the crane stands on a deck but the scenario has "
                                      "no /deck");
        }
    return 0;
}

int scenario_site_read_bodies(ld_ctx *c, const cJSON *root, scenario *s)
{
    const cJSON *arr;
    int n, n_hooks;
    TRY(scenario_read_array(c, root, "", "hooks", 0, SIM_MAX_BODIES, &arr, &n_hooks));
    TRY(scenario_read_entries(c, arr, "/hooks", load_hook, s, NULL, &s->n_bodies));
    TRY(scenario_read_array(c, root, "", "loads", 0, SIM_MAX_BODIES, &arr, &n));
    if (n_hooks + n > SIM_MAX_BODIES)
        return scenario_read_fail(c, SIM_ELIMIT, "/loads",
                                  "%d hooks and %d loads, at most %d bodies "
                                  "together are supported",
                                  n_hooks, n, SIM_MAX_BODIES);
    return scenario_read_entries(c, arr, "/loads", load_load, s, NULL, &s->n_bodies);
}

int scenario_site_read_ropes(ld_ctx *c, const cJSON *root, scenario *s, rope_extra *rx)
{
    return scenario_read_section(c, root, "ropes", SIM_MAX_ROPES, load_rope, s, rx, &s->n_ropes);
}

int scenario_site_read_obstacles(ld_ctx *c, const cJSON *root, scenario *s)
{
    return scenario_read_section(c, root, "obstacles", SIM_MAX_OBSTACLES, load_obstacle, s, NULL,
                                 &s->n_obstacles);
}

int scenario_site_read_targets(ld_ctx *c, const cJSON *root, scenario *s)
{
    return scenario_read_section(c, root, "targets", SIM_MAX_TARGETS, load_target, s, NULL,
                                 &s->n_targets);
}

int scenario_site_read_vantages(ld_ctx *c, const cJSON *root, scenario *s)
{
    return scenario_read_section(c, root, "vantage_points", SIM_MAX_VANTAGES, load_vantage, s, NULL,
                                 &s->n_vantages);
}

int scenario_site_check_ids(ld_ctx *c, const scenario *s)
{
    char p[PATH_LEN];
    /* Bodies and obstacles share one namespace: events name them by their bare ids. */
    for (int i = 0; i < s->n_bodies; i++) {
        char pj[PATH_LEN];
        scenario_site_body_path(p, s, i);
        scenario_read_path_key(p, p, "id");
        if (strcmp(s->bodies[i].id, "ground") == 0)
            return scenario_read_fail(c, SIM_ESCHEMA, p, "'ground' is reserved");
        for (int j = 0; j < i; j++)
            if (strcmp(s->bodies[j].id, s->bodies[i].id) == 0) {
                scenario_site_body_path(pj, s, j);
                return scenario_read_fail(c, SIM_ESCHEMA, p, "duplicate id '%s' (also %s)",
                                          s->bodies[i].id, pj);
            }
    }
    for (int i = 0; i < s->n_obstacles; i++) {
        snprintf(p, sizeof p, "/obstacles/%d/id", i);
        if (strcmp(s->obstacles[i].id, "ground") == 0)
            return scenario_read_fail(c, SIM_ESCHEMA, p, "'ground' is reserved");
        if (scenario_find_body(s, s->obstacles[i].id) >= 0)
            return scenario_read_fail(c, SIM_ESCHEMA, p, "id '%s' is also a hook or load",
                                      s->obstacles[i].id);
    }
    if (s->n_obstacles > 1) {
        /* Sites may carry thousands of boxes: find duplicates by sorting, not pairwise. */
        int *ix = malloc(sizeof(int) * (size_t)s->n_obstacles);
        if (!ix)
            return scenario_read_fail(c, SIM_ENOMEM, "/obstacles", "out of memory");
        for (int i = 0; i < s->n_obstacles; i++)
            ix[i] = i;
        for (int i = 1; i < s->n_obstacles; i++) { /* insertion sort: stable, no callback */
            int v = ix[i], j = i - 1;
            while (j >= 0 && strcmp(s->obstacles[ix[j]].id, s->obstacles[v].id) > 0) {
                ix[j + 1] = ix[j];
                j--;
            }
            ix[j + 1] = v;
        }
        for (int i = 1; i < s->n_obstacles; i++)
            if (strcmp(s->obstacles[ix[i]].id, s->obstacles[ix[i - 1]].id) == 0) {
                int a = ix[i] > ix[i - 1] ? ix[i] : ix[i - 1];
                int b = ix[i] > ix[i - 1] ? ix[i - 1] : ix[i];
                free(ix);
                return scenario_read_dup_id(c, "/obstacles", a, b, s->obstacles[a].id);
            }
        free(ix);
    }
    return 0;
}

/* ------------------------------------------------------------------------------------------
 * Initial geometry: default rope lengths are the distance between the ends at the start,
 * from the simulation's own forward kinematics (kinematics.c) at t = 0 with the initial
 * axis values, where the deck is level.
 */
static vec3 end_position0(const scenario *s, const rope_end *e)
{
    if (e->kind == END_TIP) {
        const crane_def *cd = &s->cranes[e->a];
        double q[SIM_MAX_AXES] = {0};
        for (int i = 0; i < cd->n_axes; i++)
            q[i] = cd->axes[i].q0;
        return sim_kin_tip(s, e->a, q, 0.0, e->b);
    }
    const body_def *b = &s->bodies[e->a];
    return v3add(b->position, qrot(qyaw(b->yaw), e->point));
}

int scenario_site_resolve_ropes(ld_ctx *c, scenario *s, crane_extra *ex, const rope_extra *rx)
{
    char p[PATH_LEN], lp[PATH_LEN];
    for (int i = 0; i < s->n_ropes; i++) {
        rope_def *r = &s->ropes[i];
        double geo = v3len(v3sub(end_position0(s, &r->top), end_position0(s, &r->bottom)));
        snprintf(p, sizeof p, "/ropes/%d", i);
        scenario_read_path_key(lp, p, "length_m");
        if (!rx[i].has_length) {
            const axis_def *ax =
                r->kind == ROPE_HOIST ? &s->cranes[r->crane].axes[r->hoist_axis] : NULL;
            if (ax && ex[r->crane].has_initial[r->hoist_axis])
                r->length0 = ax->q0;
            else if (geo < 1e-3)
                return scenario_read_fail(c, SIM_ESCHEMA, p,
                                          "its ends coincide at the start; give length_m");
            else
                r->length0 = geo;
        }
        /* The world prestretches a rope to carry its static load; a rope far shorter than
         * the distance between its ends is a typo, not a stretch. */
        if (geo > r->length0 * 1.02 + 0.01 && r->rigging != RIG_UNHOOKED)
            return scenario_read_fail(
                c, SIM_ESCHEMA, rx[i].has_length ? lp : p,
                "the ends are %.3f m apart at the start but the rope is %.3f m long", geo,
                r->length0);
        if (rx[i].k_n_per_m > 0)
            r->ea_n = rx[i].k_n_per_m * r->length0; /* k = EA / L at the initial length */
        /* A sling keeps the length it was given (slack when longer than its span); a hoist
         * rope's length is its drum's, which the prestretch sets. */
        r->length_given = r->kind == ROPE_SLING && rx[i].has_length;
    }
    /* A hoist's initial value is the length of the rope it reels, unless given. */
    for (int i = 0; i < s->n_ropes; i++) {
        rope_def *r = &s->ropes[i];
        if (r->kind != ROPE_HOIST)
            continue;
        axis_def *ax = &s->cranes[r->crane].axes[r->hoist_axis];
        if (!ex[r->crane].has_initial[r->hoist_axis]) {
            ax->q0 = r->length0;
            ex[r->crane].has_initial[r->hoist_axis] = 1;
        }
        if (ax->q0 < ax->q_min || ax->q0 > ax->q_max) {
            snprintf(p, sizeof p, "/ropes/%d", i);
            return scenario_read_fail(
                c, SIM_ESCHEMA, rx[i].has_length ? lp : p,
                "initial length %.3f m is outside the limits [%g, %g] m of hoist '%s'", ax->q0,
                ax->q_min, ax->q_max, ax->id);
        }
    }
    return 0;
}
