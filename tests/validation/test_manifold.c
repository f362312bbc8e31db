/*
 * test_manifold.c: contact on faces and edges (contact.c, the box-box manifold), checked
 * against closed-form results and force balance.
 *  - a 20 m beam set on two 1 m piers rests at the pier-top height (pier top + half height -
 *    the contact sink g / 60^2), the piers carrying m g                      +-0.5 mm, +-0.5 %
 *  - the s4 module rests on its narrower trailer bed: their edges cross, no corner of the
 *    module is over the bed                                                   +-0.5 mm
 *  - a box resting on another box: the lower one carries m g from the upper, the ground the
 *    weight of both (force balance)                                          +-0.5 %
 *  - edge on edge: two boxes turned 45 degrees about crossing axes touch in one point, at
 *    the depth and place geometry gives                                      1e-9 m
 *  - a load swinging into a structure, and into the crane's own post, is stopped by it: it
 *    never sinks in deeper than a critically damped contact spring allows, v / (omega e),
 *    with a margin of 1.5, and it swings back
 *  - a contact kept through a step (dynamics.c, sim_dyn_box_box()) measures the depths of
 *    the same material points of the moved box under the support's top plane (geometry,
 *    1e-12 m), stays within the travel times the tilt of a fresh manifold's total depth, is
 *    found afresh in the next step, and a pair moving faster than MF_SLIDE a step is not kept
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include <stdlib.h>

#include "../support/fixtures.h"
#include "sim_local.h"

#define OMEGA_C 60.0 /* the contact model's natural frequency (dynamics.c, CONTACT_OMEGA) */

static obstacle_def *add_obstacle(scenario *s, const char *id, obstacle_kind k, vec3 c, vec3 h)
{
    obstacle_def *o = &s->obstacles[s->n_obstacles++];
    memset(o, 0, sizeof *o);
    snprintf(o->id, sizeof o->id, "%s", id);
    o->kind = k;
    o->center = c;
    o->half = h;
    return o;
}

static void run(world *w, double seconds)
{
    world_inputs in = {0};
    const scenario *s = world_scenario(w);
    for (int i = 0; i < fx_steps(s, seconds); i++)
        world_step(w, &in, s->dt);
}

static void test_a_beam_rests_on_two_piers_at_the_pier_top_height(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    s->ground_z = 0;
    /* s1's piers: 1 m x 1 m, 7 m high, 16 m apart; the beam 20 m x 0.6 m x 1.5 m, 16 t,
     * dropped from 5 mm. No corner of the beam is over a pier. */
    add_obstacle(s, "pier_w", OBST_SUPPORT, v3(-8, 0, 3.5), v3(0.5, 0.5, 3.5));
    add_obstacle(s, "pier_e", OBST_SUPPORT, v3(8, 0, 3.5), v3(0.5, 0.5, 3.5));
    int b = fx_body(s, BODY_LOAD, 16000, v3(10, 0.3, 0.75), v3(0, 0, 7.755));
    world *w = world_create(s);
    assert_non_null(w);
    run(w, 10.0);
    const body_state *bs = &world_get_state(w)->body[b];
    double m = s->bodies[b].mass_kg, g = s->gravity;
    double z_ref = 7.0 + 0.75 - g / (OMEGA_C * OMEGA_C);
    vec3 x_axis = qrot(bs->q, v3(1, 0, 0));
    printf("beam on two piers: z %.5f m (reference %.5f), support %.1f N (m g %.1f), tilt %.2e, "
           "speed %.2e m/s\n",
           bs->x.z, z_ref, bs->support_n, m * g, x_axis.z, v3len(bs->v));
    assert_near(bs->x.z, z_ref, 0.0005);
    assert_near(bs->support_n, m * g, 0.005 * m * g);
    assert_near(x_axis.z, 0.0, 1e-4);
    assert_near(v3len(bs->v), 0.0, 1e-3);
    /* On the piers' eight top corners, none of which is a corner of the beam. */
    assert_int_equal(bs->n_contacts, 8);
    for (int i = 0; i < bs->n_contacts; i++) {
        assert_near(fabs(bs->anchor[i].x), 8.0, 0.5 + 1e-3);
        assert_near(fabs(bs->anchor[i].y), 0.0, 0.3 + 1e-3);
    }
    world_destroy(w);
    free(s);
}

static void test_the_s4_module_rests_on_its_narrower_trailer_bed(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    char err[512];
    int rc =
        scenario_load_file(s, "scenarios/s4-lr1600-capacity.json", NULL, 0, NULL, err, sizeof err);
    if (rc != 0)
        printf("%s\n", err);
    assert_int_equal(rc, 0);
    world *w = world_create(s);
    assert_non_null(w);
    int b = scenario_find_body(s, "module");
    assert_int_ge(b, 0);
    /* The bed is 3 m wide, the module 5 m: the bed's long edges carry it. */
    const obstacle_def *bed = &s->obstacles[0];
    assert_string_equal(bed->id, "trailer");
    assert_lt(bed->half.y, s->bodies[b].half.y);
    run(w, 5.0);
    const body_state *bs = &world_get_state(w)->body[b];
    double z_ref =
        bed->center.z + bed->half.z + s->bodies[b].half.z - s->gravity / (OMEGA_C * OMEGA_C);
    vec3 up = qrot(bs->q, v3(0, 0, 1));
    printf("module on trailer: z %.5f m (reference %.5f), support %.0f N (m g %.0f), tilt %.2e, "
           "%d friction anchors\n",
           bs->x.z, z_ref, bs->support_n, s->bodies[b].mass_kg * s->gravity,
           sqrt(up.x * up.x + up.y * up.y), bs->n_contacts);
    assert_near(bs->x.z, z_ref, 0.0005);
    assert_near(sqrt(up.x * up.x + up.y * up.y), 0.0, 1e-4);
    /* It stands on the four points where the bed's long edges cross the module's ends. */
    assert_int_equal(bs->n_contacts, 4);
    for (int i = 0; i < bs->n_contacts; i++) {
        assert_near(fabs(bs->anchor[i].x - bed->center.x), s->bodies[b].half.x, 0.01);
        assert_near(fabs(bs->anchor[i].y - bed->center.y), bed->half.y, 0.01);
    }
    world_destroy(w);
    free(s);
}

static void test_a_box_on_a_box_presses_with_its_weight(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    s->ground_z = 0;
    int lo = fx_body(s, BODY_LOAD, 3000, v3(1.5, 1.0, 0.5), v3(0, 0, 0.5));
    /* Smaller, off centre and turned: its bottom face lies inside the lower top face. */
    int up = fx_body(s, BODY_LOAD, 800, v3(0.6, 0.4, 0.3), v3(0.4, 0.2, 1.0 + 0.3 + 0.002));
    s->bodies[up].yaw = 0.3;
    world *w = world_create(s);
    assert_non_null(w);
    run(w, 8.0);
    const world_state *st = world_get_state(w);
    double g = s->gravity, m1 = s->bodies[lo].mass_kg, m2 = s->bodies[up].mass_kg;
    printf("box on box: upper support %.1f N (m g %.1f), lower support %.1f N ((m1 + m2) g "
           "%.1f), upper speed %.2e m/s\n",
           st->body[up].support_n, m2 * g, st->body[lo].support_n, (m1 + m2) * g,
           v3len(st->body[up].v));
    assert_near(st->body[up].support_n, m2 * g, 0.005 * m2 * g);
    assert_near(st->body[lo].support_n, (m1 + m2) * g, 0.005 * (m1 + m2) * g);
    assert_near(v3len(st->body[up].v), 0.0, 1e-3);
    /* It sits on the lower box, not sunk into it by more than a few millimetres. */
    double top = st->body[lo].x.z + 0.5;
    assert_near(st->body[up].x.z - 0.3, top, 0.01);
    world_destroy(w);
    free(s);
}

static sim_obb cube_turned(vec3 c, vec3 axis, double angle, double h)
{
    quat q = qaxis(axis, angle);
    sim_obb b;
    b.c = c;
    b.ax[0] = qrot(q, v3(1, 0, 0));
    b.ax[1] = qrot(q, v3(0, 1, 0));
    b.ax[2] = qrot(q, v3(0, 0, 1));
    b.h = v3(h, h, h);
    b.r = v3len(b.h);
    return b;
}

static void test_two_crossing_edges_touch_in_one_point_at_the_geometric_depth(void **state)
{
    (void)state;
    /* A cube turned 45 degrees about x has a top edge along x at z = h sqrt 2; one turned
     * about y above it has a bottom edge along y at z_c - h sqrt 2. They cross at x = y = 0,
     * overlapping by d. */
    double h = 0.5, d = 0.01, e = h * sqrt(2.0);
    sim_obb lower = cube_turned(v3(0, 0, 0), v3(1, 0, 0), M_PI / 4, h);
    sim_obb upper = cube_turned(v3(0.1, -0.2, 2 * e - d), v3(0, 1, 0), M_PI / 4, h);
    /* Shifted so the crossing is off both centres: lower's edge runs along x through
     * (x, 0, e), upper's along y through (0.1, y, e - d). */
    sim_manifold m;
    int n = sim_contact_box_box(&upper, &lower, &m);
    printf("edge on edge: %d point(s), normal (%.6f %.6f %.6f), depth %.9f at (%.6f %.6f %.6f)\n",
           n, m.n.x, m.n.y, m.n.z, m.depth[0], m.p[0].x, m.p[0].y, m.p[0].z);
    assert_int_equal(n, 1);
    assert_near(m.n.z, 1.0, 1e-9); /* from the lower box up into the upper one */
    assert_near(m.depth[0], d, 1e-9);
    assert_near(m.p[0].x, 0.1, 1e-9);
    assert_near(m.p[0].y, 0.0, 1e-9);
    assert_near(m.p[0].z, e - 0.5 * d, 1e-9);
    /* Apart by a millimetre: no contact. */
    upper.c.z += d + 0.001;
    assert_int_equal(sim_contact_box_box(&upper, &lower, &m), 0);
}

/* A box of half extents h at c, turned by q. */
static sim_obb box_at(vec3 c, quat q, vec3 h)
{
    sim_obb b;
    b.c = c;
    b.ax[0] = qrot(q, v3(1, 0, 0));
    b.ax[1] = qrot(q, v3(0, 1, 0));
    b.ax[2] = qrot(q, v3(0, 0, 1));
    b.h = h;
    b.r = v3len(h);
    return b;
}

static void test_a_contact_kept_through_a_step_measures_its_depths_again(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    fx_body(s, BODY_LOAD, 1000, v3(0.5, 0.5, 0.5), v3(0, 0, 5));
    world *w = world_create(s);
    assert_non_null(w);
    double dt = s->dt;
    /* A 2 m beam across a 1 m pier (top at z = 0.5), 1 cm into it: clipped at the pier's two
     * sides along x, so two of its four points are not corners of either box. */
    sim_obb pier = box_at(v3(0, 0, 0), qident(), v3(0.5, 0.5, 0.5));
    vec3 hb = v3(1.0, 0.2, 0.15);
    quat q0 = qident();
    vec3 c0 = v3(0.3, 0.1, 0.5 + 0.15 - 0.01);
    sim_obb beam = box_at(c0, q0, hb);
    sim_dyn_begin_step(w, dt);
    sim_mf_cache kept;
    memset(&kept, 0, sizeof kept);
    sim_manifold m0, mk, mf;
    /* 0.5 m/s: 4 mm a step, under MF_SLIDE. */
    int n0 = sim_dyn_box_box(w, &kept, &beam, &pier, 0.5, &m0);
    assert_int_equal(n0, 4);
    assert_int_equal(kept.epoch, w->mf_epoch);
    /* The beam's bottom points as fixed in it: the incident points under the midpoints. */
    vec3 local[4];
    for (int i = 0; i < n0; i++)
        local[i] = qrotinv(q0, v3sub(v3madd(m0.p[i], v3(0, 0, 1), -0.5 * m0.depth[i]), c0));
    /* Later in the step: 3 mm along x, 2 mm down and 2 mrad of tilt about y. */
    quat q1 = qmul(qaxis(v3(0, 1, 0), 0.002), q0);
    vec3 c1 = v3add(c0, v3(0.003, -0.001, -0.002));
    sim_obb moved = box_at(c1, q1, hb);
    int nk = sim_dyn_box_box(w, &kept, &moved, &pier, 0.5, &mk);
    int nf = sim_contact_box_box(&moved, &pier, &mf);
    printf("kept contact: %d points, fresh %d; depths", nk, nf);
    assert_int_equal(nk, 4);
    assert_int_equal(nf, 4);
    double sum_k = 0, sum_f = 0;
    for (int i = 0; i < nk; i++) {
        vec3 a = v3add(c1, qrot(q1, local[i])); /* the same material point, moved */
        double depth = 0.5 - a.z;
        printf(" %.6f (geometry %.6f)", mk.depth[i], depth);
        assert_near(mk.depth[i], depth, 1e-12);
        assert_near(mk.p[i].z, a.z + 0.5 * depth, 1e-12);
        sum_k += mk.depth[i];
        sum_f += mf.depth[i];
    }
    printf("; sums kept %.7f fresh %.7f m\n", sum_k, sum_f);
    assert_near(mk.n.z, 1.0, 1e-12);
    /* The clipped points slid with the beam by at most 3.2 mm, on a 2 mrad slope. */
    assert_near(sum_k, sum_f, 4 * 0.0032 * 0.002);
    /* The next step finds the contact afresh. */
    sim_dyn_begin_step(w, dt);
    nk = sim_dyn_box_box(w, &kept, &moved, &pier, 0.5, &mk);
    assert_int_equal(nk, nf);
    for (int i = 0; i < nk; i++) {
        assert_memory_equal(&mk.depth[i], &mf.depth[i], sizeof(double));
        assert_memory_equal(&mk.p[i], &mf.p[i], sizeof(vec3));
    }
    /* 5 m/s, 4 cm a step: not kept, so every evaluation is a fresh one. */
    sim_dyn_begin_step(w, dt);
    memset(&kept, 0, sizeof kept);
    sim_dyn_box_box(w, &kept, &beam, &pier, 5.0, &m0);
    assert_int_not_equal(kept.epoch, w->mf_epoch);
    nk = sim_dyn_box_box(w, &kept, &moved, &pier, 5.0, &mk);
    assert_int_equal(nk, nf);
    for (int i = 0; i < nk; i++) {
        assert_memory_equal(&mk.depth[i], &mf.depth[i], sizeof(double));
        assert_memory_equal(&mk.p[i], &mf.p[i], sizeof(vec3));
    }
    world_destroy(w);
    free(s);
}

/* Deepest overlap of the load's box with box ob at the current state (0 when apart). */
static double overlap(const world *w, int b, const sim_obb *ob)
{
    const world_state *st = world_get_state(w);
    sim_obb lb =
        sim_collision_body_box(&world_scenario(w)->bodies[b], st->body[b].x, st->body[b].q);
    sim_manifold m;
    double worst = 0;
    int n = sim_contact_box_box(&lb, ob, &m);
    for (int i = 0; i < n; i++)
        worst = fmax(worst, m.depth[i]);
    return worst;
}

/* A 2 t, 1 m cube on a 10 m rope released 30 degrees out swings through the bottom at
 * v = sqrt(2 g L (1 - cos 30)) into a 0.5 m post; either a structure on the site or the
 * crane's own part. */
static void swing_into_post(int as_part)
{
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    s->ground_z = 0;
    double L = 10.0, th0 = 30.0 * SIM_DEG, g = s->gravity;
    vec3 tip = {0, 0, 12};
    int c = fx_fixed_crane(s, tip);
    vec3 post_c = {0.8, 0, 3.0}, post_h = {0.25, 0.25, 3.0};
    if (as_part) {
        crane_def *cd = &s->cranes[c];
        part_def *pd = &cd->parts[cd->n_parts++];
        snprintf(pd->id, sizeof pd->id, "post");
        pd->kind = PART_STRUCTURE;
        pd->frame = -1;
        pd->center = post_c;
        pd->half = post_h;
    } else {
        add_obstacle(s, "post", OBST_STRUCTURE, post_c, post_h);
    }
    int b =
        fx_body(s, BODY_LOAD, 2000, v3(0.5, 0.5, 0.5), v3(-L * sin(th0), 0, tip.z - L * cos(th0)));
    fx_hoist_rope(s, c, 0, b, v3(0, 0, 0), tip, fx_wire_ea(0.02));
    world *w = world_create(s);
    assert_non_null(w);
    sim_obb post = {post_c, {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, post_h, v3len(post_h)};
    double v = sqrt(2 * g * L * (1 - cos(th0)));
    double allowed = 1.5 * v / (OMEGA_C * exp(1.0));
    double worst = 0, xmax = -INFINITY;
    int collisions = 0;
    world_inputs in = {0};
    while (world_get_state(w)->t < 4.0) {
        world_step(w, &in, s->dt);
        worst = fmax(worst, overlap(w, b, &post));
        xmax = fmax(xmax, world_get_state(w)->body[b].x.x);
        int ne;
        const sim_event *ev = world_events(w, &ne);
        for (int i = 0; i < ne; i++)
            collisions += ev[i].type == EV_COLLISION;
    }
    const body_state *bs = &world_get_state(w)->body[b];
    printf("swing into the %s post at %.2f m/s: deepest %.1f mm (allowed %.1f mm), farthest x "
           "%.3f m (post face at %.3f m), x %.3f m after 4 s, %d collision event(s)\n",
           as_part ? "crane's" : "site's", v, 1e3 * worst, 1e3 * allowed, xmax, post_c.x - post_h.x,
           bs->x.x, collisions);
    assert_gt(worst, 0.0); /* it did hit */
    assert_le(worst, allowed);
    assert_le(xmax + 0.5, post_c.x - post_h.x + allowed);
    assert_lt(bs->x.x, post_c.x - post_h.x - 0.5); /* pushed back, not through */
    assert_int_ge(collisions, 1);
    world_destroy(w);
    free(s);
}

static void test_a_swinging_load_is_stopped_by_a_structure(void **state)
{
    (void)state;
    swing_into_post(0);
}

static void test_a_swinging_load_is_stopped_by_the_cranes_own_post(void **state)
{
    (void)state;
    swing_into_post(1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_a_beam_rests_on_two_piers_at_the_pier_top_height),
        cmocka_unit_test(test_the_s4_module_rests_on_its_narrower_trailer_bed),
        cmocka_unit_test(test_a_box_on_a_box_presses_with_its_weight),
        cmocka_unit_test(test_two_crossing_edges_touch_in_one_point_at_the_geometric_depth),
        cmocka_unit_test(test_a_contact_kept_through_a_step_measures_its_depths_again),
        cmocka_unit_test(test_a_swinging_load_is_stopped_by_a_structure),
        cmocka_unit_test(test_a_swinging_load_is_stopped_by_the_cranes_own_post),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
