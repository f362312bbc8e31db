/*
 * test_contact.c: contact, robustness and determinism.
 *  - a load set on the ground comes to rest and stays within 1 mm for 60 s
 *  - a load sliding on the ground at v0 stops after v0^2 / (2 mu g) (Coulomb)  +-3 %
 *  - a load resting on a support is lifted off again by hoisting, and set down again
 *  - rope length 0.3-300 m and load 50 kg-1,000 t stay stable at the default step
 *    (no NaN, no energy growth)
 *  - two runs of the same inputs give bit-identical state hashes; other inputs do not
 *  - a load at rest sleeps: its state stays bit for bit, at rest, its supports carrying its
 *    weight (+-1 %); it wakes when its sling goes taut (lifted, the sling stretched at
 *    lift-off no more than twice its static stretch) and when another load slides into it
 *    (pushed, never passed through)
 *  - a hook and the load on its taut slings, hung from a crane that holds still, sleep
 *    together bit for bit (the legs carrying m g, +-0.5 %); a lever wakes both in that step
 *  - a sleeping load wakes before a hook lowered onto it touches it, within the rule's gap
 *    (0.1 m plus twice the hook's travel in the step), and is pressed by it
 *  - a sleeping load wakes before a slewing crane part reaches it (within its 0.5 m margin)
 *    and is pushed by it
 *  - wind: a load on the ground sleeps under 0.9 of the documented limit (the drag of the
 *    wind on its three face areas, 4 (hy hz + hx hz + hx hy), under 0.1 % of mu m g) and
 *    never at 1.1 of it; a hook and load hung from a still crane never sleep in any wind
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include <stdlib.h>
#include <string.h>

#include "../support/fixtures.h"
#include "sim_local.h"

/* dynamics.c's sleeping rule (SLEEP_FORCE, SLEEP_GAP), as docs/architecture.md states it. */
#define RULE_FORCE 1e-3
#define RULE_GAP 0.1

static void test_a_load_set_on_the_ground_rests_within_1_mm_for_60_s(void **state)
{
    (void)state;
    const double masses[] = {500, 4000, 40000};
    for (int k = 0; k < 3; k++) {
        scenario *s = calloc(1, sizeof *s);
        fx_defaults(s);
        s->ground_z = 0;
        /* Dropped from 2 cm with a small tilt and a sideways nudge. */
        int b = fx_body(s, BODY_LOAD, masses[k], v3(2.0, 1.0, 0.5), v3(0, 0, 0.52));
        s->bodies[b].roll = 0.01;
        world *w = world_create(s);
        world_state st = *world_get_state(w);
        st.body[b].v = v3(0.05, 0, 0);
        world_set_state(w, &st);
        world_inputs in = {0};
        while (world_get_state(w)->t < 10.0)
            world_step(w, &in, s->dt);
        vec3 rest = world_get_state(w)->body[b].x;
        double worst = 0;
        while (world_get_state(w)->t < 70.0) {
            world_step(w, &in, s->dt);
            worst = fmax(worst, fx_dist(world_get_state(w)->body[b].x, rest));
        }
        printf("resting %.0f kg load: sink %.2f mm, moved %.4f mm over 60 s\n", masses[k],
               1e3 * (0.5 - rest.z), 1e3 * worst);
        assert_le(worst, 1e-3);
        assert_near_lt(rest.z, 0.5, 0.01);
        world_destroy(w);
        free(s);
    }
}

static void test_a_resting_load_is_lifted_off_and_set_down_again(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    s->ground_z = 0;
    s->sway_damping_ratio = 0.002;
    int c = fx_tower_crane(s, 40, 20);
    /* Truck bed: a support 1.2 m high. */
    s->n_obstacles = 1;
    obstacle_def *o = &s->obstacles[0];
    snprintf(o->id, sizeof o->id, "truck");
    o->kind = OBST_SUPPORT;
    o->center = v3(0, 20, 0.6);
    o->half = v3(3, 1.5, 0.6);
    int b = fx_body(s, BODY_LOAD, 4000, v3(1.5, 0.6, 0.4), v3(0, 20, 1.6));
    int h = fx_body(s, BODY_HOOK, 400, v3(0.3, 0, 0), v3(0, 20, 4.8));
    vec3 tip = {0, 20, 40};
    fx_hoist_rope(s, c, 2, h, v3(0, 0, 0), tip, fx_wire_ea(0.02));
    for (int i = 0; i < 4; i++) {
        vec3 corner = {(i & 1) ? 1.5 : -1.5, (i & 2) ? 0.6 : -0.6, 0.4};
        int r = fx_rope(s, ROPE_SLING, fx_at(h, v3(0, 0, 0)), fx_at(b, corner), fx_wire_ea(0.02));
        s->ropes[r].length0 = 3.3; /* a little slack while the load rests */
    }
    world *w = world_create(s);
    world_inputs in = {0};
    for (int i = 0; i < fx_steps(s, 1); i++)
        world_step(w, &in, s->dt);
    double z_rest = world_get_state(w)->body[b].x.z;
    assert_gt(world_get_state(w)->body[b].support_n, 0.9 * 4000 * s->gravity);
    in.crane[c].lever[2] = -0.5; /* hoist up */
    while (world_get_state(w)->t < 12.0)
        world_step(w, &in, s->dt);
    double z_up = world_get_state(w)->body[b].x.z;
    assert_gt(z_up, z_rest + 1.0);
    assert_dbl_eq(world_get_state(w)->body[b].support_n, 0);
    in.crane[c].lever[2] = 0.5; /* lower */
    while (world_get_state(w)->t < 30.0)
        world_step(w, &in, s->dt);
    in.crane[c].lever[2] = 0;
    for (int i = 0; i < fx_steps(s, 2); i++)
        world_step(w, &in, s->dt);
    const world_state *ws = world_get_state(w);
    printf("lift-off: rest z %.3f m, lifted to %.3f m, set down at %.3f m\n", z_rest, z_up,
           ws->body[b].x.z);
    assert_near_lt(ws->body[b].x.z, z_rest, 0.01);
    world_destroy(w);
    free(s);
}

static void test_extreme_ropes_and_loads_stay_stable_at_the_default_step(void **state)
{
    (void)state;
    const double lengths[] = {0.3, 3, 30, 300};
    const double masses[] = {50, 5000, 1.0e6};
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 3; j++) {
            double L = lengths[i], m = masses[j];
            scenario *s = calloc(1, sizeof *s);
            fx_defaults(s);
            s->sway_damping_ratio = 0.002;
            vec3 tip = {0, 0, 400};
            int c = fx_fixed_crane(s, tip);
            int b = fx_body(s, BODY_LOAD, m, v3(0.05, 0.05, 0.05),
                            v3(L * sin(0.2), 0, 400 - L * cos(0.2)));
            /* A rope sized for the load: working stress keeps the strain near 0.3 %. */
            double ea = fmax(fx_wire_ea(0.012), m * s->gravity / 0.003);
            int r = fx_hoist_rope(s, c, 0, b, v3(0, 0, 0), tip, ea);
            s->ropes[r].damping_ratio = 0.05;
            world *w = world_create(s);
            world_inputs in = {0};
            double e0 = world_energy(w), emax = e0;
            double ref = m * s->gravity * L; /* energy scale of the swing */
            double T = 2 * M_PI * sqrt(L / s->gravity);
            double dur = fmin(60.0, 20 * T);
            while (world_get_state(w)->t < dur) {
                world_step(w, &in, s->dt);
                emax = fmax(emax, world_energy(w));
            }
            const world_state *ws = world_get_state(w);
            int finite = isfinite(ws->body[b].x.x) && isfinite(ws->body[b].v.z);
            printf("L=%6.1f m  m=%9.0f kg: finite %d, faults %u, energy growth %.2e of mgL\n", L, m,
                   finite, ws->faults, (emax - e0) / ref);
            assert_finite(ws->body[b].x.x);
            assert_finite(ws->body[b].v.z);
            assert_int_equal(ws->faults, 0);
            assert_le((emax - e0) / ref, 1e-4);
            world_destroy(w);
            free(s);
        }
}

static uint64_t run_hash(double lever)
{
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    s->ground_z = 0;
    s->sway_damping_ratio = 0.002;
    int c = fx_tower_crane(s, 40, 20);
    int h = fx_body(s, BODY_HOOK, 400, v3(0.3, 0, 0), v3(0, 20, 20));
    int b = fx_body(s, BODY_LOAD, 3000, v3(1.5, 0.6, 0.4), v3(0, 20, 16.6));
    fx_hoist_rope(s, c, 2, h, v3(0, 0, 0), v3(0, 20, 40), fx_wire_ea(0.02));
    for (int i = 0; i < 4; i++) {
        vec3 corner = {(i & 1) ? 1.5 : -1.5, (i & 2) ? 0.6 : -0.6, 0.4};
        fx_rope(s, ROPE_SLING, fx_at(h, v3(0, 0, 0)), fx_at(b, corner), fx_wire_ea(0.02));
    }
    world *w = world_create(s);
    world_inputs in = {0};
    for (int i = 0; i < fx_steps(s, 10); i++) {
        in.crane[c].lever[0] = lever * sin(i * 0.01);
        in.crane[c].lever[1] = 0.5 * lever;
        in.crane[c].lever[2] = i > fx_steps(s, 5) ? 0.3 : -0.3;
        world_step(w, &in, s->dt);
    }
    uint64_t hsh = world_hash(w);
    world_destroy(w);
    free(s);
    return hsh;
}

static void test_the_same_inputs_give_bit_identical_state_hashes(void **state)
{
    (void)state;
    uint64_t a = run_hash(0.8), b = run_hash(0.8), c = run_hash(0.8000001);
    printf("hashes: %016llx %016llx, perturbed %016llx\n", (unsigned long long)a,
           (unsigned long long)b, (unsigned long long)c);
    assert_int_equal(a, b);
    assert_int_not_equal(a, c);
}

static void test_a_sliding_load_stops_after_v2_over_2_mu_g(void **state)
{
    (void)state;
    const double v0s[] = {1.0, 2.0}, mus[] = {0.3, 0.5};
    for (int k = 0; k < 2; k++) {
        scenario *s = calloc(1, sizeof *s);
        fx_defaults(s);
        s->ground_z = 0;
        s->ground_friction = 1.0;
        s->wind.air_density = 0;
        int b = fx_body(s, BODY_LOAD, 3000, v3(1.0, 1.0, 0.25),
                        v3(0, 0, 0.25 - 3000 * 9.80665 / (3000 * 3600.0)));
        s->bodies[b].friction = mus[k];
        world *w = world_create(s);
        world_inputs in = {0};
        for (int i = 0; i < fx_steps(s, 2); i++)
            world_step(w, &in, s->dt);
        world_state st = *world_get_state(w);
        double x0 = st.body[b].x.x;
        st.body[b].v = v3(v0s[k], 0, 0);
        world_set_state(w, &st);
        for (int i = 0; i < fx_steps(s, 5); i++)
            world_step(w, &in, s->dt);
        double dist = world_get_state(w)->body[b].x.x - x0;
        double ref = v0s[k] * v0s[k] / (2 * mus[k] * s->gravity);
        printf("slide v0=%.1f m/s mu=%.1f: %.4f m, v^2/(2 mu g) %.4f m, err %.2f %%\n", v0s[k],
               mus[k], dist, ref, 100 * fabs(dist - ref) / ref);
        assert_near(dist, ref, 0.03 * ref);
        assert_lt(fabs(world_get_state(w)->body[b].v.x), 1e-3);
        world_destroy(w);
        free(s);
    }
}

/* A 4 t load resting on the ground, 1.5 x 0.6 x 0.4 m half extents, and a tower crane's hook
 * 4.4 m above its centre with four slings to its top corners `slack` longer than their span,
 * after 3 s in which the load settles. */
static world *sleeper_world(scenario *s, double slack, int *b_out, int *c_out)
{
    fx_defaults(s);
    s->ground_z = 0;
    int c = fx_tower_crane(s, 40, 20);
    int b = fx_body(s, BODY_LOAD, 4000, v3(1.5, 0.6, 0.4), v3(0, 20, 0.4));
    int h = fx_body(s, BODY_HOOK, 400, v3(0.3, 0, 0), v3(0, 20, 4.8));
    fx_hoist_rope(s, c, 2, h, v3(0, 0, 0), v3(0, 20, 40), fx_wire_ea(0.02));
    for (int i = 0; i < 4; i++) {
        vec3 corner = {(i & 1) ? 1.5 : -1.5, (i & 2) ? 0.6 : -0.6, 0.4};
        int r = fx_rope(s, ROPE_SLING, fx_at(h, v3(0, 0, 0)), fx_at(b, corner), fx_wire_ea(0.02));
        s->ropes[r].length0 = sqrt(1.5 * 1.5 + 0.6 * 0.6 + 4.0 * 4.0) + slack;
    }
    s->prestretch = 0; /* the slings keep their slack */
    *b_out = b;
    *c_out = c;
    world *w = world_create(s);
    world_inputs in = {0};
    for (int i = 0; i < fx_steps(s, 3); i++) /* it settles and falls asleep */
        world_step(w, &in, s->dt);
    return w;
}

/* Asserts that one more step leaves body b's state as it was, bit for bit: it sleeps. */
static void assert_sleeps(world *w, const scenario *s, int b)
{
    body_state before = world_get_state(w)->body[b];
    world_inputs in = {0};
    world_step(w, &in, s->dt);
    assert_int_equal(memcmp(&before, &world_get_state(w)->body[b], sizeof before), 0);
}

static void test_a_load_at_rest_sleeps_bit_for_bit_on_its_supports(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    int b, c;
    world *w = sleeper_world(s, 0.5, &b, &c);
    world_inputs in = {0};
    body_state before = world_get_state(w)->body[b];
    for (int i = 0; i < fx_steps(s, 10); i++)
        world_step(w, &in, s->dt);
    const body_state *after = &world_get_state(w)->body[b];
    printf("asleep: support %.1f N (weight %.1f N), |v| %.3g m/s, moved %.3g m in 10 s\n",
           after->support_n, 4000 * s->gravity, fx_dist(after->v, v3(0, 0, 0)),
           fx_dist(after->x, before.x));
    assert_int_equal(memcmp(&before, after, sizeof before), 0);
    assert_dbl_eq(fx_dist(after->v, v3(0, 0, 0)), 0);
    assert_dbl_eq(fx_dist(after->w, v3(0, 0, 0)), 0);
    assert_near(after->support_n, 4000 * s->gravity, 0.01 * 4000 * s->gravity);
    world_destroy(w);
    free(s);
}

static void test_a_sleeping_load_wakes_when_its_sling_goes_taut(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    int b, c;
    world *w = sleeper_world(s, 0.5, &b, &c);
    assert_sleeps(w, s, b);
    world_inputs in = {0};
    double z_rest = world_get_state(w)->body[b].x.z;
    /* The static stretch of a leg: a quarter of the weight along the leg's slope, over its
     * stiffness EA / L0. */
    const rope_def *leg = &s->ropes[1];
    double l0 = leg->length0, cos_t = 4.0 / sqrt(1.5 * 1.5 + 0.6 * 0.6 + 4.0 * 4.0);
    double stretch_static = 4000 * s->gravity / 4 / cos_t / (leg->ea_n / l0);
    double stretch_off = -1;
    in.crane[c].lever[2] = -0.5; /* hoist up */
    while (world_get_state(w)->t < 12.0) {
        world_step(w, &in, s->dt);
        const world_state *ws = world_get_state(w);
        if (stretch_off < 0 && ws->body[b].x.z > z_rest + 1e-3)
            stretch_off = ws->rope[1].length_m - ws->rope[1].length0_m;
    }
    double z_up = world_get_state(w)->body[b].x.z;
    printf("woken by its sling: lifted from %.4f to %.3f m; stretch at lift-off %.2f mm, "
           "static %.2f mm\n",
           z_rest, z_up, 1e3 * stretch_off, 1e3 * stretch_static);
    assert_gt(z_up, z_rest + 1.0);
    assert_gt(stretch_off, 0);
    assert_lt(stretch_off, 2.0 * stretch_static);
    world_destroy(w);
    free(s);
}

static void test_a_sleeping_load_wakes_when_another_slides_into_it(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    s->ground_z = 0;
    int a = fx_body(s, BODY_LOAD, 2000, v3(0.5, 0.5, 0.5), v3(0, 0, 0.5));
    int b = fx_body(s, BODY_LOAD, 2000, v3(0.5, 0.5, 0.5), v3(-2.0, 0, 0.5));
    world *w = world_create(s);
    world_inputs in = {0};
    for (int i = 0; i < fx_steps(s, 3); i++)
        world_step(w, &in, s->dt);
    assert_sleeps(w, s, a);
    /* 5 m/s on mu = 0.5 slides 2.55 m (v^2 / 2 mu g): B reaches A, 1 m away, at 3.9 m/s. */
    world_state st = *world_get_state(w);
    body_state a0 = st.body[a];
    st.body[b].v = v3(5.0, 0, 0);
    world_set_state(w, &st);
    for (int i = 0; i < fx_steps(s, 5); i++)
        world_step(w, &in, s->dt);
    const world_state *ws = world_get_state(w);
    printf("woken by a slide: A pushed %.3f m, B stopped at %.3f m (A at %.3f m)\n",
           ws->body[a].x.x - a0.x.x, ws->body[b].x.x, ws->body[a].x.x);
    assert_gt(ws->body[a].x.x - a0.x.x, 0.1);
    assert_lt(ws->body[b].x.x, ws->body[a].x.x - 0.95);
    world_destroy(w);
    free(s);
}

/* A 400 kg hook 10 m under a still tower crane's trolley and a 4 t load 4 m under it on
 * four taut slings (prestretched to hold it), no damping of any kind. */
static world *hung_world(scenario *s, double wind, int *h_out, int *b_out)
{
    fx_defaults(s);
    s->ground_z = 0;
    fx_tower_crane(s, 40, 20);
    int h = fx_body(s, BODY_HOOK, 400, v3(0.3, 0, 0), v3(0, 20, 30));
    int b = fx_body(s, BODY_LOAD, 4000, v3(1.5, 0.6, 0.4), v3(0, 20, 25.6));
    fx_hoist_rope(s, 0, 2, h, v3(0, 0, 0), v3(0, 20, 40), fx_wire_ea(0.02));
    for (int i = 0; i < 4; i++) {
        vec3 corner = {(i & 1) ? 1.5 : -1.5, (i & 2) ? 0.6 : -0.6, 0.4};
        fx_rope(s, ROPE_SLING, fx_at(h, v3(0, 0, 0)), fx_at(b, corner), fx_wire_ea(0.02));
    }
    s->wind.speed_mps = wind;
    *h_out = h;
    *b_out = b;
    return world_create(s);
}

static void test_a_hook_and_its_load_sleep_under_a_still_crane(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    int h, b;
    world *w = hung_world(s, 0, &h, &b);
    assert_non_null(w);
    world_inputs in = {0};
    for (int i = 0; i < fx_steps(s, 1); i++)
        world_step(w, &in, s->dt);
    world_state before = *world_get_state(w);
    for (int i = 0; i < fx_steps(s, 10); i++)
        world_step(w, &in, s->dt);
    const world_state *st = world_get_state(w);
    double legs = 0;
    for (int r = 1; r <= 4; r++)
        legs += st->rope[r].tension_n * (st->body[h].x.z - st->body[b].x.z - 0.4) /
                st->rope[r].length_m;
    double mg = 4000 * s->gravity;
    printf("hung and asleep: hook %d, load %d; legs carry %.1f N vertically (m g %.1f N); "
           "hook moved %.3g m, load %.3g m in 10 s\n",
           w->asleep[h], w->asleep[b], legs, mg, fx_dist(st->body[h].x, before.body[h].x),
           fx_dist(st->body[b].x, before.body[b].x));
    assert_int_equal(w->asleep[h], 1);
    assert_int_equal(w->asleep[b], 1);
    assert_int_equal(memcmp(&before.body[h], &st->body[h], sizeof before.body[h]), 0);
    assert_int_equal(memcmp(&before.body[b], &st->body[b], sizeof before.body[b]), 0);
    assert_near(legs, mg, 0.005 * mg);
    /* The slew lever: the crane moves in this step, so both wake in it and move. */
    in.crane[0].lever[0] = 0.5;
    world_step(w, &in, s->dt);
    assert_int_equal(w->asleep[h], 0);
    assert_int_equal(w->asleep[b], 0);
    for (int i = 0; i < fx_steps(s, 1); i++)
        world_step(w, &in, s->dt);
    printf("slewed 1 s: hook moved %.3f m, load %.3f m\n",
           fx_dist(world_get_state(w)->body[h].x, before.body[h].x),
           fx_dist(world_get_state(w)->body[b].x, before.body[b].x));
    assert_gt(fx_dist(world_get_state(w)->body[h].x, before.body[h].x), 0.01);
    assert_gt(fx_dist(world_get_state(w)->body[b].x, before.body[b].x), 0.001);
    world_destroy(w);
    free(s);
}

static void test_a_hung_hook_and_load_stay_awake_in_any_wind(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    int h, b;
    world *w = hung_world(s, 0.05, &h, &b);
    assert_non_null(w);
    world_inputs in = {0};
    int slept = 0;
    for (int i = 0; i < fx_steps(s, 5); i++) {
        world_step(w, &in, s->dt);
        slept += w->asleep[h] + w->asleep[b];
    }
    printf("hung in a 0.05 m/s wind: %d body-steps asleep of %d\n", slept, 2 * fx_steps(s, 5));
    assert_int_equal(slept, 0);
    world_destroy(w);
    free(s);
}

static void test_a_sleeping_load_wakes_before_a_hook_lowered_onto_it(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    s->ground_z = 0;
    int c = fx_tower_crane(s, 40, 20);
    int b = fx_body(s, BODY_LOAD, 4000, v3(1.5, 0.6, 0.4), v3(0, 20, 0.4));
    int h = fx_body(s, BODY_HOOK, 400, v3(0.3, 0, 0), v3(0, 20, 4.0));
    fx_hoist_rope(s, c, 2, h, v3(0, 0, 0), v3(0, 20, 40), fx_wire_ea(0.02));
    world *w = world_create(s);
    assert_non_null(w);
    world_inputs in = {0};
    for (int i = 0; i < fx_steps(s, 3); i++)
        world_step(w, &in, s->dt);
    assert_int_equal(w->asleep[b], 1);
    double support0 = world_get_state(w)->body[b].support_n;
    /* Lower the hook at 0.5 m/s onto the load's top (z 0.8 m). */
    in.crane[c].lever[2] = 0.5;
    double gap_wake = -1, travel = 0;
    while (world_get_state(w)->t < 12.0) {
        const world_state *st = world_get_state(w);
        double gap = st->body[h].x.z - 0.3 - 0.8, v = fx_dist(st->body[h].v, v3(0, 0, 0));
        world_step(w, &in, s->dt);
        if (gap_wake < 0 && !w->asleep[b]) {
            gap_wake = gap;
            travel = 2.0 * s->dt * v;
        }
    }
    const body_state *bs = &world_get_state(w)->body[b];
    printf("hook lowered onto a sleeping load: woken %.4f m above it (rule %.4f m); support "
           "%.0f N before, %.0f N with the hook on it\n",
           gap_wake, RULE_GAP + travel, support0, bs->support_n);
    assert_gt(gap_wake, 0.0);
    assert_lt(gap_wake, RULE_GAP + travel + 1e-9);
    assert_gt(bs->support_n, support0 + 100 * s->gravity);
    world_destroy(w);
    free(s);
}

static void test_a_sleeping_load_wakes_before_a_slewing_crane_part_reaches_it(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    s->ground_z = 0;
    int c = fx_tower_crane(s, 1.0, 5);
    crane_def *cd = &s->cranes[c];
    /* A 2 m cube on the slewing frame, its foot on the ground, 8 m out. */
    part_def *pd = &cd->parts[cd->n_parts++];
    memset(pd, 0, sizeof *pd);
    snprintf(pd->id, sizeof pd->id, "arm");
    pd->kind = PART_STRUCTURE;
    pd->frame = 0;
    pd->half = v3(1, 1, 1);
    world *probe = world_create(s);
    assert_non_null(probe);
    /* Where frame 0 puts a point 8 m out along its y axis at the ground, at slew 0. */
    xform f0 = sim_kin_frame(&probe->def, c, probe->st.crane[c].q, 0, 0);
    world_destroy(probe);
    vec3 out = xrotv(&f0, v3(0, 8, 0));
    pd->center = v3(0, 8, 1.0 - f0.p.z); /* frame 0's z is the slew axis, up */
    double r = sqrt(out.x * out.x + out.y * out.y), a0 = atan2(out.y, out.x);
    /* The load 40 degrees ahead on the same circle (the slew lever turns it positively). */
    int b = fx_body(s, BODY_LOAD, 2000, v3(0.5, 0.5, 0.5),
                    v3(r * cos(a0 + 0.7), r * sin(a0 + 0.7), 0.5));
    world *w = world_create(s);
    assert_non_null(w);
    world_inputs in = {0};
    for (int i = 0; i < fx_steps(s, 3); i++)
        world_step(w, &in, s->dt);
    assert_int_equal(w->asleep[b], 1);
    vec3 x0 = world_get_state(w)->body[b].x;
    in.crane[c].lever[0] = 1.0;
    int touched_asleep = 0, woke = 0;
    double gap_wake = -1;
    while (world_get_state(w)->t < 12.0) {
        world_step(w, &in, s->dt);
        const body_state *bs = &world_get_state(w)->body[b];
        sim_obb lb = sim_collision_body_box(&s->bodies[b], bs->x, bs->q);
        sim_manifold m;
        int touching = sim_contact_box_box(&lb, &w->parts.box[c][0], &m) > 0;
        if (!woke && !w->asleep[b]) {
            woke = 1;
            gap_wake = fx_dist(lb.c, w->parts.box[c][0].c);
        }
        touched_asleep += touching && w->asleep[b];
    }
    double pushed = fx_dist(world_get_state(w)->body[b].x, x0);
    printf("slewing part: woken with the centres %.3f m apart, steps touching it asleep %d, "
           "pushed %.3f m\n",
           gap_wake, touched_asleep, pushed);
    assert_int_equal(woke, 1);
    assert_int_equal(touched_asleep, 0);
    assert_gt(pushed, 0.1);
    world_destroy(w);
    free(s);
}

/* A 4 t load, 3 x 1.2 x 0.8 m, on the ground in a steady wind of `frac` of the sleeping
 * rule's limit; returns the body-steps it slept in 5 s after 3 s to settle. */
static int sleeps_in_wind(double frac, double *u_limit)
{
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    s->ground_z = 0;
    int b = fx_body(s, BODY_LOAD, 4000, v3(1.5, 0.6, 0.4), v3(0, 0, 0.4));
    const body_def *bd = &s->bodies[b];
    double area =
        4.0 * (bd->half.y * bd->half.z + bd->half.x * bd->half.z + bd->half.x * bd->half.y);
    double mg = bd->mass_kg * s->gravity;
    double u =
        sqrt(RULE_FORCE * bd->friction * mg / (0.5 * s->wind.air_density * bd->drag_cd * area));
    *u_limit = u;
    s->wind.speed_mps = frac * u;
    world *w = world_create(s);
    world_inputs in = {0};
    for (int i = 0; i < fx_steps(s, 3); i++)
        world_step(w, &in, s->dt);
    int slept = 0;
    for (int i = 0; i < fx_steps(s, 5); i++) {
        world_step(w, &in, s->dt);
        slept += w->asleep[b];
    }
    world_destroy(w);
    free(s);
    return slept;
}

static void test_a_load_on_the_ground_sleeps_only_in_wind_under_its_rule(void **state)
{
    (void)state;
    double u;
    int under = sleeps_in_wind(0.9, &u), over = sleeps_in_wind(1.1, &u);
    printf("wind limit %.3f m/s: asleep %d of 600 steps at 0.9 of it, %d at 1.1\n", u, under, over);
    assert_int_equal(under, 600); /* 5 s at 1/120 s */
    assert_int_equal(over, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_a_load_set_on_the_ground_rests_within_1_mm_for_60_s),
        cmocka_unit_test(test_a_sliding_load_stops_after_v2_over_2_mu_g),
        cmocka_unit_test(test_a_resting_load_is_lifted_off_and_set_down_again),
        cmocka_unit_test(test_extreme_ropes_and_loads_stay_stable_at_the_default_step),
        cmocka_unit_test(test_the_same_inputs_give_bit_identical_state_hashes),
        cmocka_unit_test(test_a_load_at_rest_sleeps_bit_for_bit_on_its_supports),
        cmocka_unit_test(test_a_sleeping_load_wakes_when_its_sling_goes_taut),
        cmocka_unit_test(test_a_sleeping_load_wakes_when_another_slides_into_it),
        cmocka_unit_test(test_a_hook_and_its_load_sleep_under_a_still_crane),
        cmocka_unit_test(test_a_hung_hook_and_load_stay_awake_in_any_wind),
        cmocka_unit_test(test_a_sleeping_load_wakes_before_a_hook_lowered_onto_it),
        cmocka_unit_test(test_a_sleeping_load_wakes_before_a_slewing_crane_part_reaches_it),
        cmocka_unit_test(test_a_load_on_the_ground_sleeps_only_in_wind_under_its_rule),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
