/*
 * test_hook_on.c: slings the rigger hooks on and off ("rigging" in docs/scenario-format.md,
 * common/world.c). A fixed sheave 10 m up (data/cranes/fixed-tip.json) lowers a 100 kg
 * hook block over a 1,000 kg box on the ground. The expected heights come from the geometry
 * of the rule (within a leg's length of its attachment point, no more than 0.5 m to the
 * side), the tensions from static equilibrium, never from the code under test.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim.h"

#define G 9.80665

/* The hook block hangs 4 m below the tip at z 6; the box (1 x 1 x 0.5 m) rests on the
 * ground with its centre `side` m from the plumb line; the 1.5 m sling goes from the hook
 * to the middle of the box's top. */
static scenario *rig(double side, const char *rigging, double load_z, int target)
{
    char text[4096];
    snprintf(text, sizeof text,
             "{\"name\": \"rigging\", \"physics\": {\"gravity\": %.5f},"
             " \"cranes\": [{\"id\": \"rig\", \"definition\": \"%s/data/cranes/fixed-tip.json\","
             "  \"position\": [0, 0, 0]}],"
             " \"hooks\": [{\"id\": \"hook\", \"crane\": \"rig\", \"mass_kg\": 100,"
             "  \"radius_m\": 0.2, \"position\": [0, 0, %.3f]}],"
             " \"loads\": [{\"id\": \"box\", \"mass_kg\": 1000, \"size\": [1, 1, 0.5],"
             "  \"position\": [%.3f, 0, %.3f]}],"
             " \"ropes\": [{\"id\": \"wire\", \"kind\": \"hoist\", \"top\": {\"crane\": \"rig\","
             "   \"tip\": \"tip\"}, \"bottom\": {\"body\": \"hook\"}, \"hoist\": \"winch\","
             "   \"diameter_m\": 0.02},"
             "  {\"id\": \"sling\", \"kind\": \"sling\", \"top\": {\"body\": \"hook\"},"
             "   \"bottom\": {\"body\": \"box\", \"point\": [0, 0, 0.25]}, \"diameter_m\": 0.016,"
             "   \"length_m\": 1.5, \"rigging\": \"%s\"}]%s}",
             G, CRANE_SOURCE_DIR, load_z + 0.25 + 1.5, side, load_z, rigging,
             target ? ", \"targets\": [{\"id\": \"down\", \"load\": \"box\","
                      " \"position\": [0, 0, 0.25], \"tolerance_m\": 0.1, \"settle_s\": 0.5}]"
                    : "");
    scenario *s = calloc(1, sizeof *s);
    char err[512];
    assert_non_null(s);
    if (scenario_load_string(s, text, strlen(text), "rig.json", NULL, NULL, 0, NULL, err,
                             sizeof err) != 0)
        fail_msg("%s", err);
    return s;
}

/* Steps with the winch lever until pred says stop or n steps; returns the steps taken. */
static int run(world *w, double lever, int n)
{
    world_inputs in;
    memset(&in, 0, sizeof in);
    in.crane[0].lever[0] = lever;
    for (int i = 0; i < n; i++)
        world_step(w, &in, world_scenario(w)->dt);
    return n;
}

static void an_unhooked_sling_carries_nothing_and_goes_on_within_reach(void **state)
{
    (void)state;
    /* Box 0.3 m off the plumb line: the leg reaches its attachment point (0.3, 0, 0.5) from
     * the hook at (0, 0, z) when (z - 0.5)^2 + 0.3^2 <= 1.5^2, i.e. z <= 1.9697 m. */
    scenario *s = rig(0.3, "unhooked", 0.25, 0);
    s->bodies[0].position.z = 6.0; /* the hook hangs high; the sling is off */
    world *w = world_create(s);
    const world_state *st = world_get_state(w);
    assert_int_equal(st->rope[1].off_hook, 1);
    run(w, 0, 240);
    assert_near(st->rope[1].tension_n, 0.0, 0);
    assert_near(st->body[1].x.z, 0.25, 0.005);
    /* Lower at 0.05 m/s (lever 0.1 of 0.5 m/s): slow enough for the rigger. */
    double z_on = NAN;
    for (int i = 0; i < 120 * 120 && isnan(z_on); i++) {
        run(w, 0.1, 1);
        if (!st->rope[1].off_hook)
            z_on = st->body[0].x.z;
    }
    fprintf(stderr, "hooked on at hook z = %.4f m (reach 1.9697 m)\n", z_on);
    assert_le(z_on, 1.9697);
    assert_ge(z_on, 1.9697 - 0.01);
    /* Hoist 1.5 m and hold: the box hangs and swings in under the hook; averaged over 20 s
     * (several swings and bounces) the sling carries its weight and the wire the weight of
     * both (static equilibrium; the sling 11 deg off vertical at most: 2 %, 3 % allowed). */
    run(w, -1, 5 * 120);
    run(w, 0, 10 * 120);
    assert_lt(0.5, st->body[1].x.z);
    double t_sling = 0, t_wire = 0;
    for (int i = 0; i < 20 * 120; i++) {
        run(w, 0, 1);
        t_sling += st->rope[1].tension_n / (20 * 120);
        t_wire += st->rope[0].tension_n / (20 * 120);
    }
    assert_near(t_sling, 1000 * G, 0.03 * 1000 * G);
    assert_near(t_wire, 1100 * G, 0.03 * 1100 * G);
    world_destroy(w);
    free(s);
}

static void a_sling_is_not_hooked_on_out_of_reach_or_on_the_move(void **state)
{
    (void)state;
    /* 0.6 m to the side: never hooked, however low the hook comes. */
    scenario *s = rig(0.6, "unhooked", 0.25, 0);
    s->bodies[0].position.z = 3.0;
    world *w = world_create(s);
    const world_state *st = world_get_state(w);
    for (int i = 0; i < 40 * 120 && st->body[0].x.z > 1.0; i++)
        run(w, 0.1, 1);
    assert_lt(st->body[0].x.z, 1.2);
    assert_int_equal(st->rope[1].off_hook, 1);
    world_destroy(w);
    free(s);
    /* On the plumb line but lowered at 0.5 m/s (over the 0.2 m/s the rigger waits for):
     * it passes the reach height (2.0 m) without being hooked, and is hooked once it
     * stops. */
    s = rig(0.0, "unhooked", 0.25, 0);
    s->bodies[0].position.z = 4.0;
    w = world_create(s);
    st = world_get_state(w);
    int passed = 0;
    for (int i = 0; i < 20 * 120 && st->body[0].x.z > 1.3; i++) {
        run(w, 1.0, 1);
        if (st->body[0].x.z < 1.9 && st->body[0].x.z > 1.3 && fabs(st->body[0].v.z) > 0.3)
            passed |= st->rope[1].off_hook;
    }
    assert_int_equal(passed, 1);
    run(w, 0, 5 * 120);
    assert_int_equal(st->rope[1].off_hook, 0);
    world_destroy(w);
    free(s);
}

static void a_set_load_is_unhooked_and_stays_down(void **state)
{
    (void)state;
    /* Hooked on from the start, the box hanging 1 m above the ground over its target. */
    scenario *s = rig(0.0, "hooked", 1.25, 1);
    world *w = world_create(s);
    const world_state *st = world_get_state(w);
    assert_int_equal(st->rope[1].off_hook, 0);
    int n_done = 0;
    for (int i = 0; i < 60 * 120 && !st->completed[0]; i++) {
        run(w, 0.4, 1); /* lower at 0.2 m/s: it lands after 5 s */
        int n;
        const sim_event *ev = world_events(w, &n);
        for (int k = 0; k < n; k++)
            n_done += ev[k].type == EV_COMPLETE;
    }
    assert_int_equal(n_done, 1);
    assert_int_equal(st->rope[1].off_hook, 1);
    assert_near(st->rope[1].tension_n, 0.0, 0);
    /* Hoist the empty hook 2 m: the box stays on the ground, and is not hooked on again on
     * the way (its target is complete). */
    run(w, -1, 4 * 120);
    run(w, 0, 2 * 120);
    assert_near(st->body[1].x.z, 0.25, 0.005);
    assert_int_equal(st->rope[1].off_hook, 1);
    assert_near(st->rope[0].tension_n, 100 * G, 0.02 * 100 * G);
    world_destroy(w);
    free(s);
}

static void rigging_is_refused_where_no_rigger_could_do_it(void **state)
{
    (void)state;
    static const char *bad[][2] = {
        {"{\"name\": \"r\", \"cranes\": [{\"id\": \"rig\", \"definition\": \"" CRANE_SOURCE_DIR
         "/data/cranes/fixed-tip.json\", \"position\": [0, 0, 0]}],"
         " \"loads\": [{\"id\": \"box\", \"mass_kg\": 1000, \"size\": [1, 1, 0.5],"
         "  \"position\": [0, 0, 5]}],"
         " \"ropes\": [{\"id\": \"wire\", \"kind\": \"hoist\", \"top\": {\"crane\": \"rig\","
         "  \"tip\": \"tip\"}, \"bottom\": {\"body\": \"box\", \"point\": [0, 0, 0.25]},"
         "  \"hoist\": \"winch\", \"diameter_m\": 0.02, \"rigging\": \"hooked\"}]}",
         "/ropes/0/rigging: only a sling from a hook block to a load is rigged"},
        {"{\"name\": \"r\", \"cranes\": [{\"id\": \"rig\", \"definition\": \"" CRANE_SOURCE_DIR
         "/data/cranes/fixed-tip.json\", \"position\": [0, 0, 0]}],"
         " \"hooks\": [{\"id\": \"hook\", \"crane\": \"rig\", \"mass_kg\": 100,"
         "  \"radius_m\": 0.2, \"position\": [0, 0, 6]}],"
         " \"loads\": [{\"id\": \"box\", \"mass_kg\": 1000, \"size\": [1, 1, 0.5],"
         "  \"position\": [0, 0, 0.25]}],"
         " \"ropes\": [{\"id\": \"wire\", \"kind\": \"hoist\", \"top\": {\"crane\": \"rig\","
         "  \"tip\": \"tip\"}, \"bottom\": {\"body\": \"hook\"}, \"hoist\": \"winch\","
         "  \"diameter_m\": 0.02},"
         " {\"id\": \"sling\", \"kind\": \"sling\", \"top\": {\"body\": \"hook\"},"
         "  \"bottom\": {\"body\": \"box\", \"point\": [0, 0, 0.25]}, \"diameter_m\": 0.016,"
         "  \"rigging\": \"unhooked\"}]}",
         "/ropes/1/rigging: an unhooked sling needs its length_m"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        scenario *s = calloc(1, sizeof *s);
        char err[512];
        assert_int_equal(scenario_load_string(s, bad[i][0], strlen(bad[i][0]), "r.json", NULL,
                                              NULL, 0, NULL, err, sizeof err),
                         SIM_ESCHEMA);
        if (!strstr(err, bad[i][1]))
            fail_msg("got '%s', expected '%s'", err, bad[i][1]);
        free(s);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(an_unhooked_sling_carries_nothing_and_goes_on_within_reach),
        cmocka_unit_test(a_sling_is_not_hooked_on_out_of_reach_or_on_the_move),
        cmocka_unit_test(a_set_load_is_unhooked_and_stays_down),
        cmocka_unit_test(rigging_is_refused_where_no_rigger_could_do_it),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
