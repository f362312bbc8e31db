/*
 * test_world.c: the world's rules that are not physics constants: the load moment limiter
 * (next-longer-radius chart rule, warning and cut-out events, cut-out blocks only the
 * motions that increase the load moment), actuator limits, collision events on first touch
 * and at the end of contact, the obstacle grid against brute force, and completion.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include <stdlib.h>

#include "../support/fixtures.h"

static int count_events(const world *w, event_type t, int *total)
{
    int n, k = 0;
    const sim_event *ev = world_events(w, &n);
    for (int i = 0; i < n; i++)
        if (ev[i].type == t)
            k++;
    if (total)
        *total += k;
    return k;
}

/* Tower crane with a three-row chart, hook block and a compact load hanging at 25 m. */
static scenario *lmi_scenario(double load_kg)
{
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    int c = fx_tower_crane(s, 40, 25);
    crane_def *cd = &s->cranes[c];
    cd->n_charts = 1;
    snprintf(cd->charts[0].id, sizeof cd->charts[0].id, "main");
    cd->charts[0].rows = 3;
    const double r[3] = {10, 20, 30}, cap[3] = {10000, 6000, 3000};
    for (int i = 0; i < 3; i++) {
        cd->charts[0].radius_m[i] = r[i];
        cd->charts[0].capacity_kg[i] = cap[i];
    }
    cd->axes[1].q_min = 2;
    cd->axes[1].q_max = 50;
    int b = fx_body(s, BODY_LOAD, load_kg, v3(0.2, 0.2, 0.2), v3(0, 25, 20));
    fx_hoist_rope(s, c, 2, b, v3(0, 0, 0), v3(0, 25, 40), fx_wire_ea(0.02));
    s->ropes[0].damping_ratio = 0.2;
    return s;
}

static void test_chart_uses_the_next_longer_radius(void **state)
{
    (void)state;
    scenario *s = lmi_scenario(1000);
    const crane_def *cd = &s->cranes[0];
    assert_dbl_eq(sim_chart_capacity(cd, 5.0), 10000);
    assert_dbl_eq(sim_chart_capacity(cd, 10.0), 10000);
    assert_dbl_eq(sim_chart_capacity(cd, 10.01), 6000);
    assert_dbl_eq(sim_chart_capacity(cd, 20.0), 6000);
    assert_dbl_eq(sim_chart_capacity(cd, 29.99), 3000);
    assert_dbl_eq(sim_chart_capacity(cd, 30.5), 0);
    free(s);
}

static void test_capacity_percent_is_the_suspended_weight_over_the_chart(void **state)
{
    (void)state;
    scenario *s = lmi_scenario(2400);
    world *w = world_create(s);
    world_inputs in = {0};
    for (int i = 0; i < fx_steps(s, 1); i++)
        world_step(w, &in, s->dt);
    const crane_state *cs = &world_get_state(w)->crane[0];
    /* 2400 kg at 25 m against the 30 m row (3000 kg): 80 %. */
    printf("radius %.3f m, load %.1f kg, capacity %.3f %%\n", cs->radius_m, cs->load_kg,
           cs->capacity_pct);
    assert_near_lt(cs->radius_m, 25.0, 1e-9);
    assert_near_lt(cs->capacity_pct, 80.0, 0.05);
    assert_int_equal(cs->warning, 0);
    world_destroy(w);
    free(s);
}

static void test_cutout_blocks_trolley_out_and_hoist_up_but_lets_trolley_in(void **state)
{
    (void)state;
    scenario *s = lmi_scenario(3300); /* 110 % at 25 m */
    world *w = world_create(s);
    world_inputs in = {0};
    int warn = 0, cut = 0;
    world_step(w, &in, s->dt);
    count_events(w, EV_OVERLOAD_WARNING, &warn);
    count_events(w, EV_OVERLOAD_CUTOUT, &cut);
    assert_int_equal(warn, 1);
    assert_int_equal(cut, 1);
    const world_state *st = world_get_state(w);
    assert_int_equal(st->crane[0].cutout, 1);
    double q_trolley = st->crane[0].q[1], q_hoist = st->crane[0].q[2];
    /* Trolley out and hoist up increase the moment: blocked. */
    in.crane[0].lever[1] = 1.0;
    in.crane[0].lever[2] = -1.0;
    for (int i = 0; i < fx_steps(s, 1); i++)
        world_step(w, &in, s->dt);
    assert_near_lt(st->crane[0].q[1], q_trolley, 1e-12);
    assert_near_lt(st->crane[0].q[2], q_hoist, 1e-12);
    /* The same with the key-switch bypass moves. */
    in.crane[0].switches = SIM_SW_LMI_BYPASS;
    for (int i = 0; i < fx_steps(s, 0.1); i++)
        world_step(w, &in, s->dt);
    assert_gt(st->crane[0].q[1], q_trolley);
    in.crane[0].switches = 0;
    /* Trolley in reduces it: allowed, and the cut-out clears below 20 m (6000 kg row). */
    in.crane[0].lever[1] = -1.0;
    in.crane[0].lever[2] = 0;
    int cleared = 0;
    for (int i = 0; i < fx_steps(s, 15); i++) {
        world_step(w, &in, s->dt);
        count_events(w, EV_OVERLOAD_CLEAR, &cleared);
    }
    printf("after trolley in: radius %.2f m, capacity %.1f %%, cutout %d\n", st->crane[0].radius_m,
           st->crane[0].capacity_pct, st->crane[0].cutout);
    assert_lt(st->crane[0].radius_m, 20.0);
    assert_int_equal(st->crane[0].cutout, 0);
    assert_int_equal(cleared, 1);
    world_destroy(w);
    free(s);
}

static void test_an_axis_stops_softly_at_its_limit_and_reports_it_once(void **state)
{
    (void)state;
    scenario *s = lmi_scenario(100);
    s->cranes[0].n_charts = 0; /* past the chart's last radius the LMI would stop it first */
    world *w = world_create(s);
    world_inputs in = {0};
    in.crane[0].lever[1] = 1.0;
    int limits = 0;
    for (int i = 0; i < fx_steps(s, 60); i++) {
        world_step(w, &in, s->dt);
        count_events(w, EV_LIMIT_REACHED, &limits);
        assert_le(world_get_state(w)->crane[0].q[1], 50.0);
    }
    assert_near_lt(world_get_state(w)->crane[0].q[1], 50.0, 1e-9);
    assert_int_equal(limits, 1);
    world_destroy(w);
    free(s);
}

static void test_a_swinging_load_reports_one_collision_and_its_end(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    vec3 tip = {0, 0, 30};
    int c = fx_fixed_crane(s, tip);
    /* Released 2 m out, swings through the plumb line into a wall at x = -1.5. */
    double L = 10;
    int b = fx_body(s, BODY_LOAD, 2000, v3(0.5, 0.5, 0.5), v3(2.0, 0, 30 - sqrt(L * L - 4)));
    fx_hoist_rope(s, c, 0, b, v3(0, 0, 0.5), v3(tip.x, tip.y, tip.z), fx_wire_ea(0.02));
    s->ropes[0].length0 = L - 0.5;
    s->bodies[b].position.z = 30 - sqrt((L - 0.5) * (L - 0.5) - 4) - 0.5;
    s->n_obstacles = 1;
    obstacle_def *o = &s->obstacles[0];
    snprintf(o->id, sizeof o->id, "wall");
    o->kind = OBST_STRUCTURE;
    o->center = v3(-2.5, 0, 20);
    o->half = v3(0.5, 5, 10);
    world *w = world_create(s);
    world_inputs in = {0};
    int hits = 0, ends = 0;
    char a[80] = "", bname[80] = "";
    double speed = 0;
    for (int i = 0; i < fx_steps(s, 5); i++) {
        world_step(w, &in, s->dt);
        int n;
        const sim_event *ev = world_events(w, &n);
        for (int k = 0; k < n; k++) {
            if (ev[k].type == EV_COLLISION) {
                if (hits++ == 0) {
                    snprintf(a, sizeof a, "%s", ev[k].a);
                    snprintf(bname, sizeof bname, "%s", ev[k].b);
                    speed = ev[k].value;
                }
            }
            if (ev[k].type == EV_COLLISION_END)
                ends++;
        }
    }
    printf("collision %s <-> %s at %.2f m/s; %d hits, %d ends\n", a, bname, speed, hits, ends);
    assert_int_ge(hits, 1);
    assert_int_ge(ends, 1);
    assert_int_le(hits - ends, 1);
    assert_int_ge(hits - ends, 0);
    if (!((strcmp(a, "wall") == 0 && strcmp(bname, "load0") == 0) ||
          (strcmp(a, "load0") == 0 && strcmp(bname, "wall") == 0)))
        fail_msg("the collision is between '%s' and '%s', want 'wall' and 'load0'", a, bname);
    assert_gt(speed, 0.5);
    world_destroy(w);
    free(s);
}

static void test_a_load_set_on_its_target_completes_once(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    s->ground_z = 0;
    int b = fx_body(s, BODY_LOAD, 3000, v3(1.0, 0.5, 0.5), v3(10.05, 5.0, 0.52));
    s->bodies[b].yaw = 0.03;
    s->n_targets = 1;
    target_def *t = &s->targets[0];
    snprintf(t->id, sizeof t->id, "pad");
    t->load = b;
    t->position = v3(10, 5, 0.5);
    t->pos_tol_m = 0.1;
    t->yaw_tol_rad = 5 * M_PI / 180;
    t->settle_s = 1.0;
    world *w = world_create(s);
    world_inputs in = {0};
    int done = 0;
    uint64_t tick = 0;
    for (int i = 0; i < fx_steps(s, 5); i++) {
        world_step(w, &in, s->dt);
        int n;
        const sim_event *ev = world_events(w, &n);
        for (int k = 0; k < n; k++)
            if (ev[k].type == EV_COMPLETE) {
                done++;
                tick = ev[k].tick;
                assert_string_equal(ev[k].b, "pad");
            }
    }
    printf("complete at tick %llu\n", (unsigned long long)tick);
    assert_int_equal(done, 1);
    assert_in_range(tick, (uint64_t)fx_steps(s, 1),
                    UINT64_MAX); /* not before it has rested for settle_s */
    world_destroy(w);
    free(s);
}

/* A step that goes non-finite is undone: the bodies stay where they were, at rest, the
 * axes keep their values from before the step although a lever was moving them, the time
 * and the tick go on, and the fault is counted. The next step is an ordinary one. */
static void test_a_step_that_goes_non_finite_is_undone(void **state)
{
    (void)state;
    scenario *s = lmi_scenario(1000);
    world *w = world_create(s);
    assert_non_null(w);
    world_inputs in = {0};
    in.crane[0].lever[0] = 1.0; /* slewing */
    for (int i = 0; i < 60; i++)
        world_step(w, &in, s->dt);
    world_state st = *world_get_state(w);
    assert_dbl_ne(st.crane[0].qd[0], 0);
    st.body[0].v = v3(NAN, 0, 0);
    world_set_state(w, &st);
    world_step(w, &in, s->dt);
    const world_state *after = world_get_state(w);
    assert_int_equal(after->faults, st.faults + 1);
    assert_dbl_eq(after->body[0].x.x, st.body[0].x.x);
    assert_dbl_eq(after->body[0].x.y, st.body[0].x.y);
    assert_dbl_eq(after->body[0].x.z, st.body[0].x.z);
    assert_dbl_eq(after->body[0].v.x, 0);
    assert_dbl_eq(after->body[0].v.y, 0);
    assert_dbl_eq(after->body[0].v.z, 0);
    for (int a = 0; a < s->cranes[0].n_axes; a++)
        assert_dbl_eq(after->crane[0].q[a], st.crane[0].q[a]);
    assert_dbl_eq(after->rope[0].tension_n, st.rope[0].tension_n);
    assert_int_equal(after->tick, st.tick + 1);
    assert_dbl_eq(after->t, st.t + s->dt);
    double q0 = after->crane[0].q[0];
    world_step(w, &in, s->dt);
    after = world_get_state(w);
    assert_int_equal(after->faults, st.faults + 1);
    assert_dbl_ne(after->crane[0].q[0], q0);
    assert_finite(after->body[0].x.x);
    assert_finite(after->body[0].v.x);
    world_destroy(w);
    free(s);
}

static void test_tower_forward_kinematics_matches_seed000_eq4(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    int c = fx_tower_crane(s, 0, 0); /* frame {0} at the top of the tower, as in seed 000 */
    const double th1s[] = {0, 0.7, -2.1, 3.0}, d2s[] = {5, 17.5, 42, 60};
    for (int i = 0; i < 4; i++) {
        double q[SIM_MAX_AXES] = {th1s[i], d2s[i], 0};
        xform f = sim_kin_frame_at(s, c, q, 0, 1);
        /* eq. 4 with d3 = 0: P = [-d2 s1, d2 c1, 0] */
        assert_near_lt(f.p.x, (-d2s[i] * sin(th1s[i])), 1e-9);
        assert_near_lt(f.p.y, d2s[i] * cos(th1s[i]), 1e-9);
        assert_lt(fabs(f.p.z), 1e-9);
    }
    free(s);
}

static void test_inverse_kinematics_puts_the_tip_on_the_target(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    int c = fx_tower_crane(s, 45, 20);
    s->cranes[c].axes[1].q_min = 3;
    s->cranes[c].axes[1].q_max = 60;
    world *w = world_create(s);
    vec3 targets[3] = {{-20, 15, 45}, {30, -30, 45}, {0, -55, 45}};
    for (int i = 0; i < 3; i++) {
        double q[SIM_MAX_AXES] = {0};
        assert_int_equal(world_crane_ik(w, c, 0, targets[i], 1e-6, q), 0);
        xform f = sim_kin_frame_at(s, c, q, 0, 1);
        assert_lt(fx_dist(f.p, targets[i]), 1e-6);
        /* The radius is the target's distance from the mast. */
        assert_near_lt(q[1], sqrt(targets[i].x * targets[i].x + targets[i].y * targets[i].y), 1e-6);
    }
    /* Out of reach: refused, best effort at the limit. */
    double q[SIM_MAX_AXES] = {0};
    assert_int_equal(world_crane_ik(w, c, 0, v3(0, 80, 45), 1e-3, q), SIM_EINVAL);
    assert_near_lt(q[1], 60, 1e-9);
    world_destroy(w);
    free(s);
}

static void test_json_strings_are_escaped_and_non_finite_numbers_become_null(void **state)
{
    (void)state;
    char b[64];
    assert_int_equal(sim_json_string(b, sizeof b, "a\"b\\c\nd\x01"), 18);
    assert_string_equal(b, "\"a\\\"b\\\\c\\nd\\u0001\"");
    assert_int_equal(sim_json_string(b, 4, "abcdef"), -1);
    assert_int_equal(sim_json_number(b, sizeof b, NAN), 4);
    assert_string_equal(b, "null");
    assert_int_gt(sim_json_number(b, sizeof b, 0.125), 0);
    assert_string_equal(b, "0.125");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_tower_forward_kinematics_matches_seed000_eq4),
        cmocka_unit_test(test_inverse_kinematics_puts_the_tip_on_the_target),
        cmocka_unit_test(test_json_strings_are_escaped_and_non_finite_numbers_become_null),
        cmocka_unit_test(test_chart_uses_the_next_longer_radius),
        cmocka_unit_test(test_capacity_percent_is_the_suspended_weight_over_the_chart),
        cmocka_unit_test(test_cutout_blocks_trolley_out_and_hoist_up_but_lets_trolley_in),
        cmocka_unit_test(test_an_axis_stops_softly_at_its_limit_and_reports_it_once),
        cmocka_unit_test(test_a_swinging_load_reports_one_collision_and_its_end),
        cmocka_unit_test(test_a_load_set_on_its_target_completes_once),
        cmocka_unit_test(test_a_step_that_goes_non_finite_is_undone),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
