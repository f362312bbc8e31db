/*
 * test_vessel.c: the parts of a vessel (its hull, its deck) are obstacles that move with the
 * deck (seed 003's prescribed heave z = A sin(2 pi t / T), roll and pitch likewise), and the
 * references here are that closed form, written out in the test.
 *  - a box resting on a deck in a 1 m / 10 s heave follows z_deck(t): its height above the
 *    moving deck top varies by less than 0.5 mm (the contact's own sink varies by
 *    2 A W^2 / w_c^2 = 0.2 mm) and stays within 5 mm of resting on it
 *  - its contact force is m (g + z_deck''(t)), z'' = -A W^2 sin(W t)       +-0.5 % of m g
 *  - on a deck that also rolls 2 degrees about a point 5 m below it (the deck top swings
 *    17 cm sideways) the box rides where it was set, by its friction anchors    +-0.5 mm
 *  - a load the rising deck meets gives a collision event in the step of its touchdown (free
 *    fall against the heave, touchdown by bisection), with its speed relative to the deck's
 *    closed-form velocity there                                                     1e-9 m/s
 *  - two runs are bit-identical (state hashes)
 *  - a target on the deck (on_deck) is where the deck carries it: a box resting on the deck
 *    at the target completes it, and the complete event's point is the target's place by
 *    the closed-form deck motion (heave, and heave with a 2 degree roll) within 5 mm, while
 *    the same target fixed in the world, or on the deck 1 m from the box, never completes
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../support/fixtures.h"

#define HEAVE_A 1.0
#define HEAVE_T 10.0

/* The deck of seed 003 (heave only unless roll_deg > 0), and one slab of the vessel on it
 * whose top is at z = 0 with the deck level. */
static int vessel(scenario *s, obstacle_kind kind, double roll_deg, vec3 origin)
{
    s->deck.enabled = 1;
    s->deck.heave_amp_m = HEAVE_A;
    s->deck.heave_period_s = HEAVE_T;
    s->deck.roll_amp_rad = roll_deg * M_PI / 180.0;
    s->deck.roll_period_s = 8.0;
    s->deck.pitch_period_s = 6.0;
    s->deck.origin = origin;
    int i = s->n_obstacles++;
    obstacle_def *o = &s->obstacles[i];
    snprintf(o->id, sizeof o->id, "deck");
    o->kind = kind;
    o->center = v3(0, 0, -0.25);
    o->half = v3(6, 6, 0.25);
    o->on_deck = 1;
    return i;
}

static double z_deck(double t)
{
    return HEAVE_A * sin(2 * M_PI * t / HEAVE_T);
}

static double zd_deck(double t)
{
    double om = 2 * M_PI / HEAVE_T;
    return HEAVE_A * om * cos(om * t);
}

static double zdd_deck(double t)
{
    double om = 2 * M_PI / HEAVE_T;
    return -HEAVE_A * om * om * sin(om * t);
}

/* The world of s with body b (the box at (0.5, -0.3, 0.5) on the slab) set down moving with the
 * deck: at t = 0 the deck is level and turns at the roll's rate about the x axis through the
 * origin 5 m down. */
static world *aboard(const scenario *s, int b)
{
    world *w = world_create(s);
    assert_non_null(w);
    world_state st = *world_get_state(w);
    double rolld = s->deck.roll_amp_rad * 2 * M_PI / 8.0;
    st.body[b].v = v3(0, -rolld * (0.5 + 5.0), zd_deck(0) + rolld * -0.3);
    st.body[b].w = v3(rolld, 0, 0);
    world_set_state(w, &st);
    return w;
}

/* A 2 t box set on the slab at t = 0 moving with it, stepped for 25 s; returns its hash. */
static uint64_t ride(double roll_deg, int check)
{
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    vessel(s, OBST_SUPPORT, roll_deg, v3(0, 0, -5.0));
    const double m = 2000;
    int b = fx_body(s, BODY_LOAD, m, v3(1.0, 0.8, 0.5), v3(0.5, -0.3, 0.5));
    s->bodies[b].drag_cd = 0;
    world *w = aboard(s, b);
    world_inputs in = {0};
    double gap_lo = INFINITY, gap_hi = -INFINITY, f_err = 0, slide = 0;
    while (world_get_state(w)->t < 25.0) {
        world_step(w, &in, s->dt);
        const world_state *cs = world_get_state(w);
        double t = cs->t;
        if (t < 5.0) /* the set-down's transient */
            continue;
        if (roll_deg == 0) {
            double gap = cs->body[b].x.z - 0.5 - z_deck(t);
            gap_lo = fmin(gap_lo, gap);
            gap_hi = fmax(gap_hi, gap);
            f_err = fmax(f_err, fabs(cs->body[b].support_n - m * (s->gravity + zdd_deck(t))));
        } else {
            /* The box's centre in the vessel's frame: undo the heave, then the roll about
             * the origin 5 m down (the x axis; pitch 0). Across the deck it must stay where
             * it was set; along the normal it sinks into its contact (checked above). */
            double roll = s->deck.roll_amp_rad * sin(2 * M_PI * t / 8.0);
            vec3 d = cs->body[b].x;
            d.z -= -5.0 + z_deck(t);
            double ly = cos(roll) * d.y + sin(roll) * d.z;
            slide = fmax(slide, hypot(d.x - 0.5, ly - (-0.3)));
        }
    }
    uint64_t hash = world_hash(w);
    if (check && roll_deg == 0) {
        double mg = m * s->gravity;
        printf("box on a 1 m / 10 s heave: height over the deck %.3f..%.3f mm (varies %.3f "
               "mm), contact force off m (g + z'') by %.1f N (%.3f %% of m g; z'' swings "
               "%.1f %% of g)\n",
               1e3 * gap_lo, 1e3 * gap_hi, 1e3 * (gap_hi - gap_lo), f_err, 100 * f_err / mg,
               100 * HEAVE_A * pow(2 * M_PI / HEAVE_T, 2) / s->gravity);
        assert_le(gap_hi - gap_lo, 0.5e-3);
        assert_le(fabs(gap_lo), 5e-3);
        assert_le(fabs(gap_hi), 5e-3);
        assert_le(f_err, 0.005 * mg);
    } else if (check) {
        printf("box on a deck heaving and rolling %.1f deg about a point 5 m down: off its "
               "place on the deck by at most %.3f mm\n",
               roll_deg, 1e3 * slide);
        assert_le(slide, 0.5e-3);
    }
    world_destroy(w);
    free(s);
    return hash;
}

static void test_a_box_on_a_heaving_deck_rides_it_and_feels_its_acceleration(void **state)
{
    (void)state;
    ride(0, 1);
}

static void test_a_box_on_a_rolling_deck_stays_where_it_was_set(void **state)
{
    (void)state;
    ride(2.0, 1);
}

static void test_a_ride_on_the_deck_is_deterministic(void **state)
{
    (void)state;
    uint64_t a = ride(2.0, 0), b = ride(2.0, 0);
    assert_int_equal(a, b);
}

static void test_the_rising_deck_meets_a_load_at_the_relative_speed(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    vessel(s, OBST_STRUCTURE, 0, v3(0, 0, 0));
    /* Let go 2 cm over a hatch cover while the deck rises at its fastest (t = 0). */
    const double gap0 = 0.02, h = 0.5;
    int b = fx_body(s, BODY_LOAD, 1000, v3(0.5, 0.5, h), v3(0, 0, h + gap0));
    s->bodies[b].drag_cd = 0;
    world *w = world_create(s);
    assert_non_null(w);
    world_inputs in = {0};
    double speed = -1, t_ev = -1;
    vec3 v_ev = {0, 0, 0};
    while (world_get_state(w)->t < 1.0 && speed < 0) {
        world_step(w, &in, s->dt);
        int n;
        const sim_event *ev = world_events(w, &n);
        for (int i = 0; i < n; i++)
            if (ev[i].type == EV_COLLISION &&
                (strcmp(ev[i].a, "deck") == 0 || strcmp(ev[i].b, "deck") == 0)) {
                speed = ev[i].value;
                t_ev = world_get_state(w)->t;
                v_ev = world_get_state(w)->body[b].v;
            }
    }
    /* Touchdown: gap0 - g t^2 / 2 = z_deck(t), by bisection. */
    double lo = 0, hi = 1.0, g = s->gravity;
    for (int i = 0; i < 100; i++) {
        double mid = 0.5 * (lo + hi);
        if (gap0 - 0.5 * g * mid * mid - z_deck(mid) > 0)
            lo = mid;
        else
            hi = mid;
    }
    double td = 0.5 * (lo + hi);
    /* The event is found at the end of the step it touched in and gives the speed of the
     * load relative to the deck there (the contact has already slowed it some). */
    double rel = fx_dist(v_ev, v3(0, 0, zd_deck(t_ev)));
    printf("the rising deck meets a load let go 2 cm above it: touchdown at %.4f s (closed "
           "form), event at %.4f s with %.4f m/s; there the load moves at %.4f m/s, %.4f m/s "
           "relative to the deck\n",
           td, t_ev, speed, sim_v3len(v_ev), rel);
    assert_in_range((uint64_t)(t_ev / s->dt + 0.5), (uint64_t)(td / s->dt),
                    (uint64_t)(td / s->dt) + 1);
    assert_near(speed, rel, 1e-9);
    world_destroy(w);
    free(s);
}

static void add_target(scenario *s, const char *id, int load, vec3 at, int on_deck)
{
    target_def *t = &s->targets[s->n_targets++];
    snprintf(t->id, sizeof t->id, "%s", id);
    t->load = load;
    t->position = at;
    t->pos_tol_m = 0.3;
    t->yaw_tol_rad = 10 * M_PI / 180;
    t->settle_s = 1.0;
    t->on_deck = on_deck;
}

/* The box of ride() set on the slab at t = 0 with three targets at its centre's place: on
 * the deck, the same fixed in the world, and on the deck 1 m off. Only the first completes,
 * where the closed-form deck motion has carried it. */
static void deck_target(double roll_deg)
{
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    vessel(s, OBST_SUPPORT, roll_deg, v3(0, 0, -5.0));
    int b = fx_body(s, BODY_LOAD, 2000, v3(1.0, 0.8, 0.5), v3(0.5, -0.3, 0.5));
    s->bodies[b].drag_cd = 0;
    add_target(s, "on_deck", b, v3(0.5, -0.3, 0.5), 1);
    add_target(s, "fixed", b, v3(0.5, -0.3, 0.5), 0);
    add_target(s, "on_deck_off", b, v3(1.5, -0.3, 0.5), 1);
    world *w = aboard(s, b);
    world_inputs in = {0};
    int n_done = 0;
    double t_done = -1;
    vec3 at = {0, 0, 0};
    while (world_get_state(w)->t < 25.0) {
        world_step(w, &in, s->dt);
        int n;
        const sim_event *ev = world_events(w, &n);
        for (int i = 0; i < n; i++)
            if (ev[i].type == EV_COMPLETE) {
                n_done++;
                assert_string_equal(ev[i].b, "on_deck");
                t_done = world_get_state(w)->t;
                at = ev[i].point;
            }
    }
    /* Where the deck has carried (0.5, -0.3, 0.5) at t_done: the roll about the x axis
     * through the origin 5 m down, then the heave. */
    double roll = s->deck.roll_amp_rad * sin(2 * M_PI * t_done / 8.0);
    double y = -0.3, z = 0.5 + 5.0;
    vec3 want = v3(0.5, cos(roll) * y - sin(roll) * z, sin(roll) * y + cos(roll) * z - 5.0);
    want.z += z_deck(t_done);
    printf("a target on a deck heaving 1 m (roll %.1f deg): complete at %.3f s at (%.4f, %.4f, "
           "%.4f), the deck carried the target to (%.4f, %.4f, %.4f): %.2f mm apart\n",
           roll_deg, t_done, at.x, at.y, at.z, want.x, want.y, want.z,
           1e3 * fx_dist(at, want));
    assert_int_equal(n_done, 1);
    assert_in_range((uint64_t)(t_done * 1000), 1000, 2000); /* the settle time, plus a step */
    assert_le(fx_dist(at, want), 5e-3);
    world_destroy(w);
    free(s);
}

static void test_a_target_on_the_heaving_deck_is_where_the_deck_carries_it(void **state)
{
    (void)state;
    deck_target(0);
}

static void test_a_target_on_the_rolling_deck_is_where_the_deck_carries_it(void **state)
{
    (void)state;
    deck_target(2.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_a_box_on_a_heaving_deck_rides_it_and_feels_its_acceleration),
        cmocka_unit_test(test_a_box_on_a_rolling_deck_stays_where_it_was_set),
        cmocka_unit_test(test_a_ride_on_the_deck_is_deterministic),
        cmocka_unit_test(test_the_rising_deck_meets_a_load_at_the_relative_speed),
        cmocka_unit_test(test_a_target_on_the_heaving_deck_is_where_the_deck_carries_it),
        cmocka_unit_test(test_a_target_on_the_rolling_deck_is_where_the_deck_carries_it),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
