/*
 * test_assess.c: the examiner (assess/) on small synthetic scenarios stepped by the real
 * world_step(): a fixed sheave 10 m up with a winch and a hook block (the overhaul ball of
 * a practical course), a ball on a pole beside it, a pole, and a corridor. Each expected
 * deduction is derived here from what the world did, by the rule's definition in
 * docs/scenario-format.md, and not from the assessor: the step the hook's chain left the
 * ground is found from the hook's own height, the step a STOP's limit ran out from the
 * signal's tick and the limit, the band of a collision from the event's impact speed.
 */
#include "assess.h"
#include "sim.h"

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

/* The rig: hook "ball" (r = 0.3 m) hangs from a sheave at z = 10 on 9 m of rope, so its
 * centre is at z = 1.0 and its bottom 0.7 m above the ground. */
static const char RIG[] =
    "{\"name\": \"assess rig\","
    " \"cranes\": [{\"id\": \"C\", \"definition\": \"data/cranes/fixed-tip.json\","
    "   \"position\": [0, 0, 0]}],"
    " \"hooks\": [{\"id\": \"ball\", \"crane\": \"C\", \"mass_kg\": 200, \"radius_m\": 0.3,"
    "   \"position\": [0, 0, 1.0]}],"
    " \"ropes\": [{\"id\": \"hoist\", \"kind\": \"hoist\", \"top\": {\"crane\": \"C\", \"tip\": "
    "\"tip\"},"
    "   \"bottom\": {\"body\": \"ball\"}, \"hoist\": \"winch\", \"falls\": 1, \"diameter_m\": "
    "0.016}],"
    " \"obstacles\": ["
    "   {\"id\": \"pole1_ball\", \"kind\": \"structure\", \"position\": [0.8, 0, 0.7], \"size\": "
    "[0.4, 0.4, 0.6]},"
    "   {\"id\": \"pole2\", \"kind\": \"structure\", \"position\": [-0.8, 0, 0], \"size\": [0.4, "
    "0.4, 3.0]}],"
    " \"targets\": %s"
    " %s}";

#define CHAIN_M 1.0

static const char COURSE[] =
    ", \"assessment\": {\"time\": {\"reference_s\": 1.0, \"points_per_s\": 2, \"max_points\": 3},"
    "  \"incomplete_points\": 11,"
    "  \"collisions\": [{\"max_speed_mps\": 0.1, \"points\": 1}, {\"max_speed_mps\": 0.5, "
    "\"points\": 4},"
    "                  {\"points\": 9}],"
    "  \"stop_response\": {\"limit_s\": 2.0, \"points\": 10},"
    "  \"motion_response\": {\"limit_s\": 3.0, \"points\": 3},"
    "  \"course\": [{\"kind\": \"ball_knocked\", \"obstacle\": \"pole1_ball\", \"points\": 7},"
    "             {\"kind\": \"chain_off_ground\", \"id\": \"corridor\", \"body\": \"ball\","
    "              \"chain_length_m\": 1.0, \"region\": {\"min\": [-5, -2], \"max\": [5, 2]},"
    "              \"points\": 6}]}";

typedef struct {
    scenario sc;
    world *w;
    as_rules r;
    assess *a;
    char text[8192];
} rig;

static int load_rig(rig *g, const char *targets, const char *assessment, char *err, size_t errlen)
{
    snprintf(g->text, sizeof g->text, RIG, targets, assessment);
    int rc = scenario_load_string(&g->sc, g->text, strlen(g->text), "rig", CRANE_SOURCE_DIR, NULL,
                                  0, NULL, err, errlen);
    if (rc != 0)
        return rc;
    return assess_rules_parse(&g->r, &g->sc, g->text, strlen(g->text), "rig", err, errlen);
}

static rig *rig_new(const char *targets, const char *assessment)
{
    rig *g = calloc(1, sizeof *g);
    assert_non_null(g);
    char err[512] = "";
    int rc = load_rig(g, targets, assessment, err, sizeof err);
    if (rc != 0)
        fail_msg("rig: %s", err);
    g->w = world_create(&g->sc);
    g->a = assess_create(&g->sc, &g->r);
    assert_non_null(g->w);
    assert_non_null(g->a);
    return g;
}

static void rig_free(rig *g)
{
    assess_destroy(g->a);
    world_destroy(g->w);
    free(g);
}

static void step(rig *g, double winch_lever)
{
    world_inputs in;
    memset(&in, 0, sizeof in);
    in.crane[0].lever[0] = winch_lever;
    world_step(g->w, &in, g->sc.dt);
    assess_step(g->a, g->w);
}

static int count_kind(const assess *a, assess_kind k)
{
    int n = 0, c = 0;
    const as_deduction *d = assess_deductions(a, &n);
    for (int i = 0; i < n; i++)
        c += d[i].kind == k;
    return c;
}

static const as_deduction *first_of(const assess *a, assess_kind k)
{
    int n = 0;
    const as_deduction *d = assess_deductions(a, &n);
    for (int i = 0; i < n; i++)
        if (d[i].kind == k)
            return &d[i];
    return NULL;
}

static void a_scenario_without_assessment_gets_the_documented_defaults(void **state)
{
    (void)state;
    rig *g = rig_new("[]", "");
    /* docs/scenario-format.md, "assessment": the defaults table. */
    assert_near(g->r.max_points, 100, 0);
    assert_near(g->r.pass_points, 70, 0);
    assert_near(g->r.reference_s, 0, 0);
    assert_int_equal(g->r.n_bands, 3);
    assert_near(g->r.bands[0].max_speed_mps, 0.3, 0);
    assert_near(g->r.bands[2].points, 25, 0);
    assert_near(g->r.stop_limit_s, 2.0, 0);
    assert_near(g->r.estop_limit_s, 1.0, 0);
    assert_near(g->r.sway_limit_rad, 2.0 * SIM_DEG, 1e-15);
    assert_int_equal(g->r.n_course, 0);
    rig_free(g);
}

static void bad_assessment_rules_are_refused_with_their_path(void **state)
{
    (void)state;
    static const struct {
        const char *assessment, *want;
    } cases[] = {
        {", \"assessment\": {\"max_point\": 1}", "rig: /assessment: unknown key 'max_point'"},
        {", \"assessment\": {\"collisions\": [{\"max_speed_mps\": 1, \"points\": 1},"
         " {\"max_speed_mps\": 0.5, \"points\": 2}]}",
         "rig: /assessment/collisions/1: max_speed_mps must ascend (0.5 after 1)"},
        {", \"assessment\": {\"course\": [{\"kind\": \"ball_knocked\", \"obstacle\": \"pole9\"}]}",
         "rig: /assessment/course/0: no obstacle 'pole9'"},
        {", \"assessment\": {\"course\": [{\"kind\": \"chain_off_ground\", \"body\": \"ball\","
         " \"chain_length_m\": 1, \"region\": {\"min\": [1, 0], \"max\": [0, 1]}}]}",
         "rig: /assessment/course/0/region: 'min' must not exceed 'max'"},
        {", \"assessment\": {\"stop_response\": {\"limit_s\": -1}}",
         "rig: /assessment/stop_response: 'limit_s' = -1 is outside 0..600"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        rig *g = calloc(1, sizeof *g);
        assert_non_null(g);
        char err[512] = "";
        int rc = load_rig(g, "[]", cases[i].assessment, err, sizeof err);
        assert_int_equal(rc, SIM_ESCHEMA);
        assert_string_equal(err, cases[i].want);
        free(g);
    }
}

/* Closed form: a hook d to the side of the sheave and h below it hangs at atan(d / h). */
static void the_sway_angle_is_the_ropes_angle_from_the_vertical(void **state)
{
    (void)state;
    rig *g = rig_new("[]", "");
    world_state st = *world_get_state(g->w);
    vec3 tip = world_tip_position(g->w, 0, 0);
    const double d = 1.5, h = 8.0;
    st.body[0].x = v3(tip.x + d * cos(0.3), tip.y + d * sin(0.3), tip.z - h);
    world_set_state(g->w, &st);
    assert_near(assess_sway_angle(g->w, 0), atan(d / h), 1e-12);
    rig_free(g);
}

/* The chain leaves the ground when the ball's bottom (centre minus 0.3 m) is more than the
 * chain's length above it: one deduction, at the first such step; the corridor holds the
 * whole rig. Lowering it back and hoisting again is a second departure. */
static void the_chain_leaving_the_ground_in_the_corridor_is_deducted_each_time(void **state)
{
    (void)state;
    rig *g = rig_new("[]", COURSE);
    uint64_t want[2] = {0, 0};
    int n_want = 0, was_on = 1;
    /* Up 1 s (and 1 s of braking), down 2 s, up 2 s: the levers ramp at 0.5 m/s^2. */
    for (int i = 0; i < 8 * 120; i++) {
        double lever = i < 120   ? -1.0
                       : i < 240 ? 0.0
                       : i < 480 ? 1.0
                       : i < 600 ? 0.0
                       : i < 840 ? -1.0
                                 : 0.0;
        step(g, lever);
        const world_state *st = world_get_state(g->w);
        int on = st->body[0].x.z - 0.3 - g->sc.ground_z <= CHAIN_M;
        if (was_on && !on && n_want < 2)
            want[n_want++] = st->tick;
        was_on = on;
    }
    assert_int_equal(n_want, 2);
    assert_int_equal(count_kind(g->a, AS_CHAIN_OFF_GROUND), 2);
    int n = 0;
    const as_deduction *d = assess_deductions(g->a, &n);
    int k = 0;
    for (int i = 0; i < n; i++)
        if (d[i].kind == AS_CHAIN_OFF_GROUND) {
            assert_int_equal(d[i].tick, want[k]);
            assert_near(d[i].points, 6, 0);
            k++;
        }
    rig_free(g);
}

/* The ball swings into the ball on pole 1 and back into pole 2: the first touch of the ball
 * costs the course rule's 7 points once (and no collision points), every touch of pole 2
 * the points of its impact speed's band, but a touch less than 1 s after the pair separated
 * (a rebound of the same contact). */
static void a_knocked_ball_is_a_course_deduction_and_a_pole_a_collision(void **state)
{
    (void)state;
    rig *g = rig_new("[]", COURSE);
    world_state st = *world_get_state(g->w);
    st.body[0].v = v3(1.2, 0, 0);
    world_set_state(g->w, &st);
    int ball_hits = 0;
    double want_points = 0;
    uint64_t first_ball = 0, pole_end = 0;
    int pole_ended = 0;
    for (int i = 0; i < 8 * 120; i++) {
        step(g, 0);
        int n = 0;
        const sim_event *ev = world_events(g->w, &n);
        for (int e = 0; e < n; e++) {
            if (ev[e].type == EV_COLLISION_END && !strcmp(ev[e].a, "pole2")) {
                pole_end = ev[e].tick;
                pole_ended = 1;
            }
            if (ev[e].type != EV_COLLISION)
                continue;
            if (!strcmp(ev[e].a, "pole1_ball") || !strcmp(ev[e].b, "pole1_ball")) {
                if (ball_hits++ == 0)
                    first_ball = ev[e].tick;
                continue;
            }
            /* a touch within 1 s of the pair's separation is a rebound of the same one */
            if (pole_ended && (double)(ev[e].tick - pole_end) * g->sc.dt < 1.0)
                continue;
            /* The bands of COURSE: up to 0.1 m/s 1, up to 0.5 4, beyond 9. */
            want_points += ev[e].value <= 0.1 ? 1 : ev[e].value <= 0.5 ? 4 : 9;
        }
    }
    assert_in_range(ball_hits, 1, 1000);
    assert_int_equal(count_kind(g->a, AS_BALL_KNOCKED), 1);
    assert_int_equal(first_of(g->a, AS_BALL_KNOCKED)->tick, first_ball);
    assert_near(first_of(g->a, AS_BALL_KNOCKED)->points, 7, 0);
    double got = 0;
    int n = 0;
    const as_deduction *d = assess_deductions(g->a, &n);
    for (int i = 0; i < n; i++)
        if (d[i].kind == AS_COLLISION)
            got += d[i].points;
    if (!(want_points > 0))
        fail_msg("pole2 was never hit (collision points %g)", want_points);
    assert_near(got, want_points, 0);
    rig_free(g);
}

/* At rest: every axis below 2 % of its top speed (0.5 m/s winch: 0.01 m/s). */
static int at_rest(const rig *g)
{
    return fabs(world_get_state(g->w)->crane[0].qd[0]) <= 0.02 * 0.5;
}

/* A STOP while hoisting, ignored for 3 s: one deduction when the 2 s limit runs out (240
 * steps after the signal's tick), and the response timed to the first step at rest. A HOIST
 * answered after 1 s costs nothing; a LOWER never answered costs its 3 points at 3 s. */
static void stop_and_motion_signals_are_timed_against_their_limits(void **state)
{
    (void)state;
    rig *g = rig_new("[]", COURSE);
    const double dt = g->sc.dt;
    for (int i = 0; i < 60; i++)
        step(g, 0);
    uint64_t hoist_tick = world_get_state(g->w)->tick;
    assess_signal(g->a, hoist_tick, SIG_HOIST);
    for (int i = 0; i < 120; i++)
        step(g, 0);
    uint64_t moved = 0;
    for (int i = 0; i < 120; i++) {
        step(g, -1);
        if (!moved && world_get_state(g->w)->crane[0].qd[0] < -0.05 * 0.5)
            moved = world_get_state(g->w)->tick;
    }
    uint64_t stop_tick = world_get_state(g->w)->tick;
    assess_signal(g->a, stop_tick, SIG_STOP);
    uint64_t rest = 0;
    for (int i = 0; i < 600; i++) {
        step(g, i < 360 ? -1 : 0);
        if (!rest && at_rest(g))
            rest = world_get_state(g->w)->tick;
    }
    uint64_t lower_tick = world_get_state(g->w)->tick;
    assess_signal(g->a, lower_tick, SIG_LOWER);
    for (int i = 0; i < 1300; i++)
        step(g, 0);

    assert_int_equal(count_kind(g->a, AS_MOTION_RESPONSE), 1);
    assert_int_equal(count_kind(g->a, AS_STOP_RESPONSE), 1);
    const as_deduction *sd = first_of(g->a, AS_STOP_RESPONSE);
    assert_int_equal(sd->tick, stop_tick + (uint64_t)llround(2.0 / dt));
    assert_near(sd->points, 10, 0);
    const as_deduction *md = first_of(g->a, AS_MOTION_RESPONSE);
    assert_int_equal(md->tick, lower_tick + (uint64_t)llround(3.0 / dt));
    int n = 0;
    const as_signal *s = assess_signals(g->a, &n);
    assert_int_equal(n, 3);
    assert_int_equal(s[0].signal, SIG_HOIST);
    assert_int_equal(s[0].answered, 1);
    assert_int_equal(s[0].late, 0);
    assert_int_equal(s[0].response_tick, moved);
    assert_int_equal(s[1].signal, SIG_STOP);
    assert_int_equal(s[1].answered, 1);
    assert_int_equal(s[1].late, 1);
    assert_int_equal(s[1].response_tick, rest);
    assert_int_equal(s[2].answered, 0);
    assert_int_equal(s[2].late, 1);
    /* the LOWER's window (10 s) ran out 1,200 steps after it was given */
    assert_int_equal(s[2].end_tick, lower_tick + (uint64_t)llround(10.0 / dt));
    assert_int_equal(s[1].end_tick, rest);
    rig_free(g);
}

/* A session that ends 3 s in: 2 points a second beyond the 1 s reference, capped at 3; the
 * rig has no target, so nothing is incomplete; the score is what is left of 100. */
static void a_slow_lift_costs_time_beyond_the_reference_up_to_its_cap(void **state)
{
    (void)state;
    rig *g = rig_new("[]", COURSE);
    for (int i = 0; i < 360; i++)
        step(g, 0);
    /* No targets: no incomplete deduction. */
    assess_finish(g->a, g->w);
    assert_int_equal(count_kind(g->a, AS_INCOMPLETE), 0);
    const as_deduction *t = first_of(g->a, AS_TIME);
    assert_non_null(t);
    double took = 360 * g->sc.dt;
    assert_near(t->value, took, 1e-9);
    assert_near(t->points, fmin(3.0, (took - 1.0) * 2), 1e-9);
    assert_near(assess_score(g->a), 100 - t->points, 1e-9);
    assert_int_equal(assess_passed(g->a), 1);
    /* Nothing counts after the end. */
    assess_signal(g->a, 400, SIG_STOP);
    step(g, -1);
    int n = 0;
    assess_deductions(g->a, &n);
    assert_int_equal(n, 1);
    rig_free(g);
}

/* A 500 kg block on one sling under a hook block, lowered at full speed onto the ground: the
 * landing is the first step the ground carries half its weight after half a second in the
 * air, and it costs the sway points when the hoist rope is then more than 2 degrees from the
 * vertical (the tip straight above the hook is 0). Still: no deduction. Swinging (pushed at
 * 2 m/s): one, with the rope's angle at that step. */
static const char LANDING[] =
    "{\"name\": \"landing rig\","
    " \"cranes\": [{\"id\": \"C\", \"definition\": \"data/cranes/fixed-tip.json\","
    "   \"position\": [0, 0, 0]}],"
    " \"hooks\": [{\"id\": \"hook\", \"crane\": \"C\", \"mass_kg\": 50, \"radius_m\": 0.2,"
    "   \"position\": [0, 0, 5.0]}],"
    " \"loads\": [{\"id\": \"block\", \"mass_kg\": 500, \"size\": [1, 1, 1], \"position\": [0, 0, "
    "3.0]}],"
    " \"ropes\": [{\"id\": \"hoist\", \"kind\": \"hoist\", \"top\": {\"crane\": \"C\", \"tip\": "
    "\"tip\"},"
    "   \"bottom\": {\"body\": \"hook\"}, \"hoist\": \"winch\", \"falls\": 1, \"diameter_m\": "
    "0.016},"
    "  {\"id\": \"sling\", \"kind\": \"sling\", \"top\": {\"body\": \"hook\"},"
    "   \"bottom\": {\"body\": \"block\", \"point\": [0, 0, 0.5]}, \"diameter_m\": 0.016}]}";

static void landing(double push, int *n_sway, double *want_angle, double *got_angle)
{
    scenario *sc = calloc(1, sizeof *sc);
    assert_non_null(sc);
    char err[512] = "";
    if (scenario_load_string(sc, LANDING, strlen(LANDING), "landing", CRANE_SOURCE_DIR, NULL, 0,
                             NULL, err, sizeof err) != 0)
        fail_msg("%s", err);
    as_rules r;
    assert_int_equal(
        assess_rules_parse(&r, sc, LANDING, strlen(LANDING), "landing", err, sizeof err), 0);
    world *w = world_create(sc);
    assess *a = assess_create(sc, &r);
    assert_non_null(w);
    assert_non_null(a);
    world_state st = *world_get_state(w);
    st.body[0].v = v3(push, 0, 0);
    st.body[1].v = v3(push, 0, 0);
    world_set_state(w, &st);
    int b = scenario_find_body(sc, "block"), off = 0, airborne = 0;
    double weight = 500 * sc->gravity;
    *want_angle = -1;
    for (int i = 0; i < 12 * 120; i++) {
        world_inputs in;
        memset(&in, 0, sizeof in);
        in.crane[0].lever[0] = 1.0; /* pay out */
        world_step(w, &in, sc->dt);
        assess_step(a, w);
        const world_state *now = world_get_state(w);
        if (now->body[b].support_n <= 0) {
            airborne |= ++off >= 60;
        } else {
            off = 0;
            if (airborne && now->body[b].support_n >= 0.5 * weight && *want_angle < 0) {
                vec3 tip = world_tip_position(w, 0, 0), hook = now->body[0].x;
                double dx = tip.x - hook.x, dy = tip.y - hook.y, dz = tip.z - hook.z;
                *want_angle = atan(sqrt(dx * dx + dy * dy) / fabs(dz));
                airborne = 0;
            }
        }
    }
    assert_ge(*want_angle, 0); /* it landed */
    *n_sway = count_kind(a, AS_LANDING_SWAY);
    *got_angle = *n_sway ? first_of(a, AS_LANDING_SWAY)->value : 0;
    assess_destroy(a);
    world_destroy(w);
    free(sc);
}

static void a_load_landed_swinging_costs_the_sway_points(void **state)
{
    (void)state;
    int n = 0;
    double want = 0, got = 0;
    landing(0, &n, &want, &got);
    assert_near_lt(want, 0, 2.0 * SIM_DEG);
    assert_int_equal(n, 0);
    landing(2.0, &n, &want, &got);
    if (!(want > 2.0 * SIM_DEG))
        fail_msg("the pushed block landed at %.2f deg: not a swinging landing", want / SIM_DEG);
    assert_int_equal(n, 1);
    assert_near(got, want, 1e-9);
}

/* The same feed gives the same deductions, byte for byte. */
static void two_runs_of_the_same_feed_agree(void **state)
{
    (void)state;
    rig *g[2];
    for (int k = 0; k < 2; k++) {
        g[k] = rig_new("[]", COURSE);
        world_state st = *world_get_state(g[k]->w);
        st.body[0].v = v3(1.2, 0.3, 0);
        world_set_state(g[k]->w, &st);
        for (int i = 0; i < 600; i++) {
            if (i == 100)
                assess_signal(g[k]->a, world_get_state(g[k]->w)->tick, SIG_STOP);
            step(g[k], i < 300 ? -1 : 0.5);
        }
        assess_finish(g[k]->a, g[k]->w);
    }
    int n0 = 0, n1 = 0;
    const as_deduction *d0 = assess_deductions(g[0]->a, &n0);
    const as_deduction *d1 = assess_deductions(g[1]->a, &n1);
    assert_int_equal(n0, n1);
    assert_in_range(n0, 3, AS_MAX_DEDUCTIONS);
    assert_memory_equal(d0, d1, (size_t)n0 * sizeof *d0);
    rig_free(g[0]);
    rig_free(g[1]);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(a_scenario_without_assessment_gets_the_documented_defaults),
        cmocka_unit_test(bad_assessment_rules_are_refused_with_their_path),
        cmocka_unit_test(the_sway_angle_is_the_ropes_angle_from_the_vertical),
        cmocka_unit_test(the_chain_leaving_the_ground_in_the_corridor_is_deducted_each_time),
        cmocka_unit_test(a_knocked_ball_is_a_course_deduction_and_a_pole_a_collision),
        cmocka_unit_test(stop_and_motion_signals_are_timed_against_their_limits),
        cmocka_unit_test(a_slow_lift_costs_time_beyond_the_reference_up_to_its_cap),
        cmocka_unit_test(a_load_landed_swinging_costs_the_sway_points),
        cmocka_unit_test(two_runs_of_the_same_feed_agree),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
