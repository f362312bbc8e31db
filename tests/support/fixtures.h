/*
 * fixtures.h: scenarios built in code for the validation tests, so that a physics check
 * depends on the simulation alone and not on the scenario loader. Each builder starts from
 * a zeroed scenario and fills only what the check needs.
 */
#ifndef CRANE_TEST_FIXTURES_H
#define CRANE_TEST_FIXTURES_H

#include "sim.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#include <math.h>
#include <stdio.h>
#include <string.h>

/* Number of steps of s->dt in `seconds`. */
static inline int fx_steps(const scenario *s, double seconds)
{
    return (int)(seconds / s->dt + 0.5);
}

static inline void fx_defaults(scenario *s)
{
    memset(s, 0, sizeof *s);
    snprintf(s->name, sizeof s->name, "fixture");
    s->dt = 1.0 / 120.0;
    s->gravity = 9.80665;
    s->ground_z = -1000.0; /* far below: no contact unless a test wants it */
    s->ground_friction = 0.5;
    s->sway_damping_ratio = 0.0;
    s->prestretch = 1;
    s->wind.air_density = 1.225;
}

/* A crane with no chain: a fixed tip at `tip` and one hoist axis (index 0). */
static inline int fx_fixed_crane(scenario *s, vec3 tip)
{
    int c = s->n_cranes++;
    crane_def *cd = &s->cranes[c];
    snprintf(cd->id, sizeof cd->id, "C%d", c);
    cd->radius_axis = -1;
    cd->n_tips = 1;
    snprintf(cd->tips[0].id, sizeof cd->tips[0].id, "tip");
    cd->tips[0].frame = -1;
    cd->tips[0].offset = tip;
    cd->n_axes = 1;
    axis_def *h = &cd->axes[0];
    snprintf(h->id, sizeof h->id, "hoist");
    h->kind = AXIS_HOIST;
    h->q_min = 0.1;
    h->q_max = 1000;
    h->v_max = 1.0;
    h->a_max = 1.0;
    h->moment_sign = -1;
    return c;
}

/* A horizontal-jib tower crane per seed 000: slew (axis 0) about the vertical, trolley
 * (axis 1) along the jib at height `height`, hoist (axis 2). Tip on the trolley. */
static inline int fx_tower_crane(scenario *s, double height, double trolley0)
{
    int c = s->n_cranes++;
    crane_def *cd = &s->cranes[c];
    snprintf(cd->id, sizeof cd->id, "T%d", c);
    cd->family = CRANE_TOWER;
    cd->base_offset = v3(0, 0, height);
    cd->n_axes = 3;
    axis_def *a = cd->axes;
    snprintf(a[0].id, sizeof a[0].id, "slew");
    a[0].kind = AXIS_REVOLUTE;
    a[0].q_min = -1e9;
    a[0].q_max = 1e9;
    a[0].v_max = 0.2;
    a[0].a_max = 0.5;
    snprintf(a[1].id, sizeof a[1].id, "trolley");
    a[1].kind = AXIS_PRISMATIC;
    a[1].alpha = -M_PI / 2; /* seed 000 eq. 2: the trolley runs along y1 */
    a[1].q_min = -1e6;
    a[1].q_max = 1e6;
    a[1].q0 = trolley0;
    a[1].v_max = 1.0;
    a[1].a_max = 1.0;
    a[1].moment_sign = 1;
    snprintf(a[2].id, sizeof a[2].id, "hoist");
    a[2].kind = AXIS_HOIST;
    a[2].q_min = 0.5;
    a[2].q_max = 1000;
    a[2].v_max = 1.0;
    a[2].a_max = 1.0;
    a[2].moment_sign = -1;
    cd->n_tips = 1;
    snprintf(cd->tips[0].id, sizeof cd->tips[0].id, "trolley");
    cd->tips[0].frame = 1;
    cd->radius_axis = 0;
    return c;
}

static inline int fx_body(scenario *s, body_kind kind, double mass, vec3 half, vec3 pos)
{
    int b = s->n_bodies++;
    body_def *bd = &s->bodies[b];
    snprintf(bd->id, sizeof bd->id, "%s%d", kind == BODY_HOOK ? "hook" : "load", b);
    bd->kind = kind;
    bd->mass_kg = mass;
    bd->half = half;
    bd->position = pos;
    bd->drag_cd = 1.2;
    bd->friction = 0.5;
    bd->crane = -1;
    bd->rotator_axis = -1;
    return b;
}

/* EA of a steel wire rope of diameter d (seed 003 eq. 18-19, f = 0.58, E = 1e11 Pa). */
static inline double fx_wire_ea(double d)
{
    return 1.0e11 * 0.58 * M_PI * d * d / 4.0;
}

static inline int fx_rope(scenario *s, rope_kind kind, rope_end top, rope_end bottom, double ea)
{
    int r = s->n_ropes++;
    rope_def *rd = &s->ropes[r];
    snprintf(rd->id, sizeof rd->id, "R%d", r);
    rd->kind = kind;
    rd->top = top;
    rd->bottom = bottom;
    rd->crane = -1;
    rd->hoist_axis = -1;
    rd->falls = 1;
    rd->ea_n = ea;
    rd->damping_ratio = 0.0;
    return r;
}

static inline rope_end fx_tip(int crane, int tip)
{
    rope_end e = {END_TIP, crane, tip, {0, 0, 0}};
    return e;
}

static inline rope_end fx_at(int body, vec3 p)
{
    rope_end e = {END_BODY, body, 0, p};
    return e;
}

/* Hoist rope from a crane tip to a body; its length is the geometric distance. */
static inline int fx_hoist_rope(scenario *s, int crane, int axis, int body, vec3 point,
                                vec3 tip_world, double ea)
{
    int r = fx_rope(s, ROPE_HOIST, fx_tip(crane, 0), fx_at(body, point), ea);
    rope_def *rd = &s->ropes[r];
    rd->crane = crane;
    rd->hoist_axis = axis;
    vec3 p = s->bodies[body].position;
    vec3 d = {tip_world.x - p.x - point.x, tip_world.y - p.y - point.y,
              tip_world.z - p.z - point.z};
    rd->length0 = sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    return r;
}

static inline double fx_dist(vec3 a, vec3 b)
{
    return sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z));
}

#endif
