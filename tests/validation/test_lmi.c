/*
 * test_lmi.c: the load moment limiter on s4 (seed 004, a 51.7 t lift at 88.4 % of chart),
 * against references computed here from the scenario's masses and chart rows and from the
 * closed-form braking distance, never from the limiter's own functions:
 *  - luffing down at full speed into the cut-out: the boom stops within its braking
 *    distance (one step plus v^2 / (2 a) from the rate it had when the limiter acted, a the
 *    limiter's stop ramp, half the drive's a_max),
 *    the radius never passes the longest chart radius that still carries the load, and the
 *    capacity never goes more than 2 % past 100 %;
 *  - the boom dithering across a chart row's edge (88 % on one side, 98 % on the other)
 *    gives one warning per crossing of the 1 % band (here one), not one per dither;
 *  - a load lifted off at 89.9 % of chart, swinging and bouncing so its measured weight
 *    crosses 90 %, gives one warning per crossing of the 89-90 % band, counted here from the
 *    percentage the state shows.
 * s4's module starts on the trailer: each case first hoists it clear.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include <stdio.h>
#include <stdlib.h>

#include "../support/fixtures.h"

#define S4 "scenarios/s4-lr1600-capacity.json"

static world *load_s4(const char *const *ov, int n_ov, scenario **s_out)
{
    scenario *s = calloc(1, sizeof *s);
    assert_non_null(s);
    char err[512];
    int rc = scenario_load_file(s, S4, ov, n_ov, NULL, err, sizeof err);
    if (rc != 0)
        printf("%s\n", err);
    assert_int_equal(rc, 0);
    world *w = world_create(s);
    assert_non_null(w);
    *s_out = s;
    return w;
}

/* What the LMI must count as the load (seed 004 eq. 3): every body (hook blocks with their
 * rigging, the load) and the crane's additional mass. */
static double total_load_kg(const scenario *s, int c)
{
    double m = s->cranes[c].additional_mass_kg;
    for (int b = 0; b < s->n_bodies; b++)
        m += s->bodies[b].mass_kg; /* rigging is part of a hook's mass_kg */
    return m;
}

static int count(const world *w, event_type t)
{
    int n, k = 0;
    const sim_event *ev = world_events(w, &n);
    for (int i = 0; i < n; i++)
        k += ev[i].type == t;
    return k;
}

/* s4's module rests on the trailer: the hoist lifts it for 12 s at full speed (2.75 m
 * clear, more than the 1.3 m the boom's head comes down while luffing out to 38 m), then it
 * hangs still until t = 20 s. Returns the hoist axis. */
static int lift_off(world *w, const scenario *s, int c, world_inputs *in)
{
    int hoist = scenario_find_axis(&s->cranes[c], "hoist");
    assert_int_ge(hoist, 0);
    while (world_get_state(w)->t < 20.0) {
        in->crane[c].lever[hoist] = world_get_state(w)->t < 12.0 ? -1.0 : 0.0; /* up */
        world_step(w, in, s->dt);
    }
    in->crane[c].lever[hoist] = 0;
    return hoist;
}

static void test_s4_cut_out_at_full_luff_speed_stops_within_the_braking_distance(void **state)
{
    (void)state;
    scenario *s;
    world *w = load_s4(NULL, 0, &s);
    int c = scenario_find_crane(s, "LR1600");
    int luff = scenario_find_axis(&s->cranes[c], "luff");
    assert_int_ge(c, 0);
    assert_int_ge(luff, 0);
    const axis_def *ax = &s->cranes[c].axes[luff];
    const chart_def *ch = &s->cranes[c].charts[s->cranes[c].chart];
    /* The chart rule (next longer listed radius): the load is carried up to the longest
     * listed radius whose capacity is at least the load; just past it the next row. */
    double load = total_load_kg(s, c), r_limit = 0, pct_next = 0;
    for (int i = 0; i < ch->rows; i++)
        if (ch->capacity_kg[i] >= load) {
            r_limit = ch->radius_m[i];
            pct_next = i + 1 < ch->rows ? 100 * load / ch->capacity_kg[i + 1] : 999;
        }
    printf("s4: load %.0f kg; carried up to %.1f m; the next row would be %.1f %%\n", load, r_limit,
           pct_next);
    assert_near(r_limit, 38.0, 1e-9);
    assert_gt(pct_next, 102.0); /* without the margin the step itself overshoots */

    world_inputs in = {0};
    lift_off(w, s, c, &in);
    assert_int_equal(world_get_state(w)->crane[c].warning, 0); /* the lift's own warning is over */
    assert_int_equal(world_get_state(w)->crane[c].cutout, 0);
    in.crane[c].lever[luff] = -1.0; /* boom down: the radius grows */
    int cutouts = 0, warnings = 0;
    double q_cut = 0, v_cut = 0, max_pct = 0, max_r = 0, v_max_seen = 0;
    while (world_get_state(w)->t < 80.0) {
        world_step(w, &in, s->dt);
        const crane_state *cs = &world_get_state(w)->crane[c];
        v_max_seen = fmax(v_max_seen, fabs(cs->qd[luff]));
        warnings += count(w, EV_OVERLOAD_WARNING);
        if (count(w, EV_OVERLOAD_CUTOUT) > 0 && cutouts++ == 0) {
            q_cut = cs->q[luff];
            v_cut = cs->qd[luff];
        }
        if (cutouts > 0) {
            max_pct = fmax(max_pct, cs->capacity_pct);
            max_r = fmax(max_r, cs->radius_m);
        }
    }
    const crane_state *cs = &world_get_state(w)->crane[c];
    double travel = fabs(cs->q[luff] - q_cut);
    /* docs/architecture.md: a cut-out stops the motion at half its drive's deceleration */
    double a_brake = 0.5 * ax->a_max;
    double brake = fabs(v_cut) * s->dt + v_cut * v_cut / (2 * a_brake);
    printf("cut-out at luff %.4f deg, rate %.4f deg/s (v_max %.4f, reached %.4f); ran on "
           "%.4f deg, braking distance %.4f deg; radius at most %.3f m; capacity at most "
           "%.2f %%; %d cut-out and %d warning events\n",
           q_cut / SIM_DEG, v_cut / SIM_DEG, ax->v_max / SIM_DEG, v_max_seen / SIM_DEG,
           travel / SIM_DEG, brake / SIM_DEG, max_r, max_pct, cutouts, warnings);
    assert_int_equal(cutouts, 1);  /* one crossing, one event, however long the lever is held */
    assert_int_equal(warnings, 1); /* the 90 % row was passed once */
    assert_near(v_max_seen, ax->v_max, 1e-9);    /* it was at full luff speed */
    assert_near(fabs(cs->qd[luff]), 0.0, 1e-12); /* stopped, and stays stopped */
    assert_le(travel, brake + 1e-9);
    assert_le(max_r, r_limit + 1e-6);
    assert_lt(max_pct, 102.0);
    assert_int_equal(cs->cutout, 1);
    world_destroy(w);
    free(s);
}

/* The luff angle (rad) of s4 at which the radius is r: r = 1.5 + 84 cos(luff) (lr1600.json). */
static double luff_for_radius(double r)
{
    return acos((r - 1.5) / 84.0);
}

static void test_a_boom_dithering_across_a_chart_row_edge_warns_once(void **state)
{
    (void)state;
    scenario *s;
    world *w = load_s4(NULL, 0, &s);
    int c = scenario_find_crane(s, "LR1600");
    int luff = scenario_find_axis(&s->cranes[c], "luff");
    world_inputs in = {0};
    lift_off(w, s, c, &in);
    /* 36 m is a row edge: 88.4 % inside it, 98.5 % past it. The boom goes out to 36.15 m,
     * then dithers between 35.9 and 36.15 m six times: the band (1 % in %, and 1 % in
     * radius since the chart is a step) is left only below 36 / 1.01 = 35.64 m. */
    double lo = luff_for_radius(35.9), hi = luff_for_radius(36.15);
    int warnings = 0, clears = 0, passes = 0, going_out = 1;
    while (world_get_state(w)->t < 260.0 && passes < 12) {
        const crane_state *cs = &world_get_state(w)->crane[c];
        double q = cs->q[luff];
        if (going_out && q <= hi) {
            going_out = 0;
            passes++;
        } else if (!going_out && q >= lo) {
            going_out = 1;
            passes++;
        }
        in.crane[c].lever[luff] = going_out ? -0.3 : 0.3;
        world_step(w, &in, s->dt);
        warnings += count(w, EV_OVERLOAD_WARNING);
        clears += count(w, EV_OVERLOAD_CLEAR);
    }
    printf("%d passes across the 36 m edge: %d warnings, %d clears, warning now %d\n", passes,
           warnings, clears, world_get_state(w)->crane[c].warning);
    assert_int_equal(passes, 12);
    assert_int_equal(warnings, 1);
    assert_int_equal(clears, 0);
    /* and out of the band for real: the boom up to 35.3 m clears it, once */
    in.crane[c].lever[luff] = 0.3;
    while (world_get_state(w)->crane[c].q[luff] < luff_for_radius(35.3) &&
           world_get_state(w)->t < 420.0) {
        world_step(w, &in, s->dt);
        clears += count(w, EV_OVERLOAD_CLEAR);
    }
    assert_int_equal(clears, 1);
    world_destroy(w);
    free(s);
}

static void test_a_swaying_load_near_90_percent_warns_once_per_crossing(void **state)
{
    (void)state;
    /* The module 48.95 t instead of 48 t (89.9 % of chart hanging still), resting on the
     * trailer 2 m off the hook's line, hook moved with it, and lifted off (12 s of hoist):
     * it swings and bounces, and its measured weight by a few per cent about 89.9 %. */
    const char *ov[] = {"/loads/0/mass_kg=48950", "/loads/0/position=[35.1, 2, 4.0]",
                        "/hooks/0/position=[35.1, 2, 16.6]"};
    scenario *s;
    world *w = load_s4(ov, 3, &s);
    int c = scenario_find_crane(s, "LR1600");
    int hoist = scenario_find_axis(&s->cranes[c], "hoist");
    world_inputs in = {0};
    /* Crossings counted from the percentage the state shows, with the band the docs give:
     * a warning when it reaches 90 %, the next only after it fell below 89 %. */
    int armed = 1, crossings = 0, raw_up = 0, warnings = 0;
    double prev = 0, lo = 1e9, hi = 0;
    while (world_get_state(w)->t < 120.0) {
        in.crane[c].lever[hoist] = world_get_state(w)->t < 12.0 ? -1.0 : 0.0;
        world_step(w, &in, s->dt);
        double p = world_get_state(w)->crane[c].capacity_pct;
        if (world_get_state(w)->t > 14) {
            lo = fmin(lo, p);
            hi = fmax(hi, p);
        }
        if (armed && p >= 90.0) {
            crossings++;
            armed = 0;
        } else if (!armed && p < 89.0) {
            armed = 1;
        }
        raw_up += prev < 90.0 && p >= 90.0;
        prev = p;
        warnings += count(w, EV_OVERLOAD_WARNING);
    }
    printf("swaying load: capacity %.2f..%.2f %%; %d crossings of the band, %d of 90 %% alone, "
           "%d warnings\n",
           lo, hi, crossings, raw_up, warnings);
    assert_ge(hi, 90.0);
    assert_lt(lo, 89.0);
    assert_ge(crossings, 3);
    assert_int_equal(warnings, crossings);
    assert_int_gt(raw_up, crossings); /* without the band it would have flickered */
    world_destroy(w);
    free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_s4_cut_out_at_full_luff_speed_stops_within_the_braking_distance),
        cmocka_unit_test(test_a_boom_dithering_across_a_chart_row_edge_warns_once),
        cmocka_unit_test(test_a_swaying_load_near_90_percent_warns_once_per_crossing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
