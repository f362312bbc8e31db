/*
 * test_seeds.c: the shipped seed scenarios against the figures their papers give, each
 * reference computed here from first principles.
 *  - s3-wire-swing (seed 003): 10 t on a 25 mm wire, 4.59 m, released 2.0 m off centre:
 *    tension between mg cos(th0) and mg (3 - 2 cos(th0)), i.e. 9.0 t and 12.0 t      +-1 %
 *  - s2-gantry-travel (seed 002): tanh ramp 0 -> 0.25 m/s, peak acceleration
 *    0.125 m/s^2 at t = 3 s; mean force in the hanging cable over 0-15 s = m g     +-1 %
 *  - s1-tandem-beam (seed 001): two cranes lift one beam; each holds it in the ratio of
 *    the lever arms (statics): the hoist ropes and the HUD's share (cl_view_share)  +-2 %
 *  - s4-lr1600-capacity (seed 004): 51.7 t at 35.1 m against 58.5 t -> 88.4 %     +-0.1
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "client.h"

#include "../support/fixtures.h"

/* The body's x axis in the world frame. */
static vec3 qrot_x(quat q)
{
    return v3(1 - 2 * (q.y * q.y + q.z * q.z), 2 * (q.x * q.y + q.w * q.z),
              2 * (q.x * q.z - q.w * q.y));
}

static world *load_world(const char *path, scenario **s_out)
{
    scenario *s = calloc(1, sizeof *s);
    char err[512];
    int rc = scenario_load_file(s, path, NULL, 0, NULL, err, sizeof err);
    if (rc != 0)
        printf("%s\n", err);
    assert_int_equal(rc, 0);
    world *w = world_create(s);
    assert_non_null(w);
    *s_out = s;
    return w;
}

static void test_s3_wire_tension_swings_between_9_and_12_tonnes(void **state)
{
    (void)state;
    scenario *s;
    world *w = load_world("scenarios/s3-wire-swing.json", &s);
    int r = scenario_find_rope(s, "wire");
    int c = scenario_find_crane(s, "rig");
    int b = scenario_find_body(s, "load");
    assert_int_ge(r, 0);
    assert_int_ge(c, 0);
    assert_int_ge(b, 0);
    /* The reference from the file's own geometry: offset and length at release. */
    vec3 tip = world_tip_position(w, c, 0);
    vec3 x0 = world_get_state(w)->body[b].x;
    double L = fx_dist(tip, x0);
    double off = sqrt((x0.x - tip.x) * (x0.x - tip.x) + (x0.y - tip.y) * (x0.y - tip.y));
    double th0 = asin(off / L), m = s->bodies[b].mass_kg, g = s->gravity;
    double tmin_ref = m * g * cos(th0), tmax_ref = m * g * (3 - 2 * cos(th0));
    double tmin = INFINITY, tmax = 0;
    world_inputs in = {0};
    while (world_get_state(w)->t < 12.0) {
        world_step(w, &in, s->dt);
        double T = world_get_state(w)->rope[r].tension_n;
        tmin = fmin(tmin, T);
        tmax = fmax(tmax, T);
    }
    printf("s3: L %.3f m, th0 %.2f deg; tension %.3f..%.3f t, reference %.3f..%.3f t\n", L,
           th0 * 180 / M_PI, tmin / g / 1000, tmax / g / 1000, tmin_ref / g / 1000,
           tmax_ref / g / 1000);
    assert_near(tmin, tmin_ref, 0.01 * tmin_ref);
    assert_near(tmax, tmax_ref, 0.01 * tmax_ref);
    /* Seed 003 reports 9 t to 12 t. */
    assert_near(tmin / g / 1000, 9.0, 0.09);
    assert_near(tmax / g / 1000, 12.0, 0.12);
    world_destroy(w);
    free(s);
}

static void test_s2_gantry_ramp_and_mean_hanging_cable_force(void **state)
{
    (void)state;
    scenario *s;
    world *w = load_world("scenarios/s2-gantry-travel.json", &s);
    int c = scenario_find_crane(s, "G");
    int ax = scenario_find_axis(&s->cranes[c], "travel");
    int r = scenario_find_rope(s, "hanging");
    int b = scenario_find_body(s, "load");
    assert_int_ge(c, 0);
    assert_int_ge(ax, 0);
    assert_int_ge(r, 0);
    assert_int_ge(b, 0);
    world_inputs in = {0};
    double peak = 0, t_peak = 0, sum = 0, prev_v = world_get_state(w)->crane[c].qd[ax];
    long n = 0;
    while (world_get_state(w)->t < 15.0 - 1e-9) {
        world_step(w, &in, s->dt);
        const world_state *st = world_get_state(w);
        double v = st->crane[c].qd[ax];
        double a = (v - prev_v) / s->dt;
        prev_v = v;
        if (a > peak) {
            peak = a;
            t_peak = st->t;
        }
        sum += st->rope[r].tension_n;
        n++;
    }
    double v_end = world_get_state(w)->crane[c].qd[ax];
    double mean = sum / (double)n, ref = s->bodies[b].mass_kg * s->gravity;
    printf("s2: v(15 s) %.4f m/s, peak acceleration %.4f m/s^2 at %.3f s, mean hanging force "
           "%.1f N (m g = %.1f N, %.2f %%)\n",
           v_end, peak, t_peak, mean, ref, 100 * (mean - ref) / ref);
    assert_near(v_end, 0.25, 0.0025);
    assert_near(peak, 0.125, 0.00125);
    assert_near(t_peak, 3.0, 0.05);
    assert_near(mean, ref, 0.01 * ref);
    world_destroy(w);
    free(s);
}

static void test_s4_lr1600_capacity_is_88_4_percent(void **state)
{
    (void)state;
    scenario *s;
    world *w = load_world("scenarios/s4-lr1600-capacity.json", &s);
    int c = scenario_find_crane(s, "LR1600");
    assert_int_ge(c, 0);
    /* The module starts on its trailer: pick it (hoist until it is 1 m up), then let the
     * limiter's 0.5 s filter and the pick's bounce settle. */
    int mod = scenario_find_body(s, "module"), hoist = scenario_find_axis(&s->cranes[c], "hoist");
    assert_int_ge(mod, 0);
    double z0 = world_get_state(w)->body[mod].x.z;
    world_inputs in = {0};
    in.crane[c].lever[hoist] = -1;
    while (world_get_state(w)->body[mod].x.z < z0 + 1.0 && world_get_state(w)->t < 60.0)
        world_step(w, &in, s->dt);
    in.crane[c].lever[hoist] = 0;
    double t1 = world_get_state(w)->t + 20.0;
    while (world_get_state(w)->t < t1)
        world_step(w, &in, s->dt);
    /* The hung module keeps a slow, lightly damped bounce from the pick: the limiter's mean
     * over 30 s is the static reading. */
    double sum = 0;
    int n = 0;
    for (; n < fx_steps(s, 30.0); n++) {
        world_step(w, &in, s->dt);
        sum += world_get_state(w)->crane[c].capacity_pct;
    }
    double mean_pct = sum / n;
    const crane_state *cs = &world_get_state(w)->crane[c];
    /* Reference from seed 004 eq. 3 with the scenario's own masses and the chart row. */
    double total = s->cranes[c].additional_mass_kg;
    for (int b = 0; b < s->n_bodies; b++)
        total += s->bodies[b].mass_kg;
    double chart = sim_chart_capacity(&s->cranes[c], cs->radius_m);
    printf("s4: radius %.2f m, total %.0f kg, chart %.0f kg, LMI load %.0f kg, capacity %.2f %% "
           "(mean over 30 s %.2f %%; eq. 3: %.2f %%)\n",
           cs->radius_m, total, chart, cs->load_kg, cs->capacity_pct, mean_pct,
           100 * total / chart);
    assert_near(cs->radius_m, 35.1, 0.05);
    assert_near(total, 51700, 50.0); /* 114,017 lb = 51,717 kg */
    assert_near(chart, 58500, 1.0);
    assert_near(mean_pct, 88.4, 0.1);
    world_destroy(w);
    free(s);
}

/* A beam on two hooks, hanging still: statics give crane A the weight times the lever arm
 * of B's lug over the lugs' distance, and B the rest (the lugs 9.5 m west and 7.0 m east of
 * the centre: 42.4 % and 57.6 %). Both the hoist ropes (beam share + hook block) and the
 * HUD's share (cl_view_share(), from the slings' tensions and poses a client has) are
 * checked against it within 2 % (the slings hang vertical; what is left is the bounce of
 * the stop, damped over 20 s). The tilt the HUD shows is asin of the beam's long axis. */
static void test_s1_two_cranes_share_one_beam_by_its_lever_arms(void **state)
{
    (void)state;
    scenario *s;
    world *w = load_world("scenarios/s1-tandem-beam.json", &s);
    int ca = scenario_find_crane(s, "A"), cb = scenario_find_crane(s, "B");
    int ha = scenario_find_axis(&s->cranes[ca], "hoist"),
        hb = scenario_find_axis(&s->cranes[cb], "hoist");
    int ra = scenario_find_rope(s, "hoist_a"), rb = scenario_find_rope(s, "hoist_b");
    int la = scenario_find_rope(s, "leg_a"), lb = scenario_find_rope(s, "leg_b");
    int beam = scenario_find_body(s, "beam");
    int hka = scenario_find_body(s, "hook_a"), hkb = scenario_find_body(s, "hook_b");
    assert_int_ge(ca, 0);
    assert_int_ge(cb, 0);
    assert_int_ge(ha, 0);
    assert_int_ge(hb, 0);
    assert_int_ge(ra, 0);
    assert_int_ge(rb, 0);
    assert_int_ge(la, 0);
    assert_int_ge(lb, 0);
    assert_int_ge(beam, 0);
    double z0 = world_get_state(w)->body[beam].x.z;
    world_inputs in = {0};
    in.crane[ca].lever[ha] = -0.5;
    in.crane[cb].lever[hb] = -0.5;
    while (world_get_state(w)->t < 20.0)
        world_step(w, &in, s->dt);
    in.crane[ca].lever[ha] = 0;
    in.crane[cb].lever[hb] = 0;
    while (world_get_state(w)->t < 40.0)
        world_step(w, &in, s->dt);
    const world_state *st = world_get_state(w);
    double g = s->gravity, m = s->bodies[beam].mass_kg;
    /* The lever arms from the scenario's lug points (the beam's frame: x along it). */
    double xa = s->ropes[la].bottom.point.x, xb = s->ropes[lb].bottom.point.x;
    double frac_a = xb / (xb - xa), frac_b = -xa / (xb - xa);
    double share_a = frac_a * m + s->bodies[hka].mass_kg;
    double share_b = frac_b * m + s->bodies[hkb].mass_kg;
    double ta = st->rope[ra].tension_n / g, tb = st->rope[rb].tension_n / g;
    vec3 x = qrot_x(st->body[beam].q);
    /* What a client's view holds of it: the poses and the tensions. */
    static proto_view v;
    memset(&v, 0, sizeof v);
    v.n_bodies = s->n_bodies;
    v.n_ropes = s->n_ropes;
    for (int b = 0; b < s->n_bodies; b++) {
        v.x[b] = st->body[b].x;
        v.q_body[b] = st->body[b].q;
    }
    for (int r = 0; r < s->n_ropes; r++)
        v.tension_n[r] = st->rope[r].tension_n;
    cl_share sh;
    assert_int_equal(cl_view_share(s, &v, &sh), 0);
    printf("s1: beam lifted %.2f m, tilt %.3f deg (HUD %.3f); hoist A %.0f kg (ref %.0f), "
           "B %.0f kg (ref %.0f); HUD A %.2f %% (ref %.2f), B %.2f %% (ref %.2f), "
           "%.1f + %.1f kN\n",
           st->body[beam].x.z - z0, asin(x.z) * 180 / M_PI, sh.tilt_deg, ta, share_a, tb,
           share_b, sh.share_pct[ca], 100 * frac_a, sh.share_pct[cb], 100 * frac_b,
           sh.share_n[ca] / 1000, sh.share_n[cb] / 1000);
    assert_int_equal(sh.load, beam);
    assert_gt(st->body[beam].x.z - z0, 2.0);
    assert_near(ta, share_a, 0.02 * share_a);
    assert_near(tb, share_b, 0.02 * share_b);
    assert_near(sh.share_pct[ca], 100 * frac_a, 2.0 * frac_a);
    assert_near(sh.share_pct[cb], 100 * frac_b, 2.0 * frac_b);
    assert_near(sh.share_n[ca], frac_a * m * g, 0.02 * frac_a * m * g);
    assert_near(sh.tilt_deg, fabs(asin(x.z)) * 180 / M_PI, 1e-9);
    assert_lt(sh.tilt_deg, 0.5);
    world_destroy(w);
    free(s);
}

/* The HUD's tilt of a beam pitched by a known angle about its short axis: the closed form,
 * asin of its long axis's z; and no share for a load on one crane's hook. */
static void test_s1_hud_tilt_of_a_beam_pitched_3_degrees(void **state)
{
    (void)state;
    scenario *s;
    world *w = load_world("scenarios/s1-tandem-beam.json", &s);
    int beam = scenario_find_body(s, "beam");
    assert_int_ge(beam, 0);
    static proto_view v;
    memset(&v, 0, sizeof v);
    double a = 3.0 * M_PI / 180; /* about -y: the long axis x rises by sin(a) */
    for (int b = 0; b < s->n_bodies; b++)
        v.q_body[b] = (quat){1, 0, 0, 0};
    v.q_body[beam] = (quat){cos(a / 2), 0, -sin(a / 2), 0};
    cl_share sh;
    assert_int_equal(cl_view_share(s, &v, &sh), 0);
    assert_near(sh.tilt_deg, 3.0, 1e-9);
    world_destroy(w);
    free(s);
    scenario *one;
    world *w1 = load_world("scenarios/s0-tower-lift.json", &one);
    memset(&v, 0, sizeof v);
    assert_int_equal(cl_view_share(one, &v, &sh), -1);
    world_destroy(w1);
    free(one);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_s3_wire_tension_swings_between_9_and_12_tonnes),
        cmocka_unit_test(test_s2_gantry_ramp_and_mean_hanging_cable_force),
        cmocka_unit_test(test_s4_lr1600_capacity_is_88_4_percent),
        cmocka_unit_test(test_s1_two_cranes_share_one_beam_by_its_lever_arms),
        cmocka_unit_test(test_s1_hud_tilt_of_a_beam_pitched_3_degrees),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
