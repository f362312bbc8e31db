/*
 * test_motion.c: the suspended load under crane motion, against closed forms.
 *  - steady trolley acceleration a: mean sway angle atan(a/g)                    +-1 %
 *  - steady slewing at omega, load radius r: cone angle with tan = omega^2 r / g  +-1 %
 *  - steady wind: deflection atan(drag / weight), drag = 0.5 rho Cd A v^2           +-1 %
 *  - heave compensation (seed 003 eq. 24-27, 1 m / 10 s wave): by crane the tip stays
 *    within 1 mm of still; by winch with a 0.1 s lag the load stays within 0.15 m
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include <stdlib.h>

#include "../support/fixtures.h"

static double rope_angle(const world *w, int crane, int body, vec3 *d_out)
{
    vec3 tip = world_tip_position(w, crane, 0);
    vec3 x = world_get_state(w)->body[body].x;
    vec3 d = {tip.x - x.x, tip.y - x.y, tip.z - x.z};
    if (d_out)
        *d_out = d;
    return atan2(sqrt(d.x * d.x + d.y * d.y), d.z);
}

static void test_steady_trolley_acceleration_gives_mean_sway_atan_a_over_g(void **state)
{
    (void)state;
    const double accs[] = {0.2, 0.5};
    for (int k = 0; k < 2; k++) {
        double a = accs[k], L = 20.0;
        scenario *s = calloc(1, sizeof *s);
        fx_defaults(s);
        s->wind.air_density = 0;
        s->sway_damping_ratio = 0.1; /* let the transient die so the mean is the steady angle */
        int c = fx_tower_crane(s, 50, 10);
        s->cranes[c].axes[1].v_max = 1e4;
        s->cranes[c].axes[1].a_max = a;
        vec3 tip = {0, 10, 50}; /* slew 0: the trolley runs along +y (seed 000 eq. 4) */
        int b = fx_body(s, BODY_LOAD, 3000, v3(0.05, 0.05, 0.05), v3(0, 10, 50 - L));
        fx_hoist_rope(s, c, 2, b, v3(0, 0, 0), tip, fx_wire_ea(0.02));
        world *w = world_create(s);
        world_inputs in = {0};
        in.crane[c].lever[1] = 1.0;
        double sum = 0;
        int n = 0;
        while (world_get_state(w)->t < 80.0) {
            world_step(w, &in, s->dt);
            if (world_get_state(w)->t > 50.0) {
                vec3 d;
                rope_angle(w, c, b, &d);
                sum += atan2(d.y, d.z); /* the load lags behind the trolley */
                n++;
            }
        }
        double mean = sum / n, ref = atan(a / s->gravity);
        printf("trolley a=%.2f m/s^2: mean sway %.5f rad, atan(a/g) %.5f rad, err %.3f %%\n", a,
               mean, ref, 100 * fabs(mean - ref) / ref);
        assert_near(mean, ref, 0.01 * ref);
        world_destroy(w);
        free(s);
    }
}

static void test_steady_slewing_gives_the_conical_pendulum_angle(void **state)
{
    (void)state;
    const double omegas[] = {0.1, 0.2};
    for (int k = 0; k < 2; k++) {
        double om = omegas[k], L = 15.0, d = 20.0;
        scenario *s = calloc(1, sizeof *s);
        fx_defaults(s);
        s->wind.air_density = 0;
        s->sway_damping_ratio = 0.1;
        int c = fx_tower_crane(s, 50, d);
        s->cranes[c].axes[0].v_max = om;
        s->cranes[c].axes[0].a_max = 0.02;
        vec3 tip = {0, d, 50};
        int b = fx_body(s, BODY_LOAD, 3000, v3(0.05, 0.05, 0.05), v3(0, d, 50 - L));
        fx_hoist_rope(s, c, 2, b, v3(0, 0, 0), tip, fx_wire_ea(0.02));
        world *w = world_create(s);
        world_inputs in = {0};
        in.crane[c].lever[0] = 1.0;
        double sum_tan = 0, sum_ref = 0;
        int n = 0;
        while (world_get_state(w)->t < 120.0) {
            world_step(w, &in, s->dt);
            if (world_get_state(w)->t > 90.0) {
                const vec3 x = world_get_state(w)->body[b].x;
                double th = rope_angle(w, c, b, NULL);
                double r = sqrt(x.x * x.x + x.y * x.y);
                double wz = world_get_state(w)->crane[c].qd[0];
                sum_tan += tan(th);
                sum_ref += wz * wz * r / s->gravity;
                n++;
            }
        }
        double got = sum_tan / n, ref = sum_ref / n;
        printf("slewing omega=%.2f rad/s: tan(theta) %.6f, omega^2 r/g %.6f, err %.3f %%\n", om,
               got, ref, 100 * fabs(got - ref) / ref);
        assert_near(got, ref, 0.01 * ref);
        world_destroy(w);
        free(s);
    }
}

/* A knuckle-boom crane per seed 003: slew, main boom luff, knuckle, on a heaving deck. */
static int knuckle_on_deck(scenario *s, vec3 *tip_out, int *load_out)
{
    fx_defaults(s);
    s->deck.enabled = 1;
    s->deck.heave_amp_m = 1.0;
    s->deck.heave_period_s = 10.0;
    int c = s->n_cranes++;
    crane_def *cd = &s->cranes[c];
    snprintf(cd->id, sizeof cd->id, "K");
    cd->family = CRANE_KNUCKLE;
    cd->on_deck = 1;
    cd->base_offset = v3(0, 0, 6);
    cd->n_axes = 4;
    axis_def *a = cd->axes;
    const char *ids[4] = {"slew", "main", "knuckle", "winch"};
    for (int i = 0; i < 4; i++) {
        snprintf(a[i].id, sizeof a[i].id, "%s", ids[i]);
        a[i].kind = i < 3 ? AXIS_REVOLUTE : AXIS_HOIST;
        a[i].q_min = -10;
        a[i].q_max = 10;
        a[i].v_max = 0.5;
        a[i].a_max = 5.0;
    }
    a[1].alpha = M_PI / 2;
    a[1].q0 = 0.6;
    a[2].a = 12.0;
    a[2].q0 = -1.2;
    a[3].q_min = 0.5;
    a[3].q_max = 100;
    a[3].v_max = 2.0;
    a[3].a_max = 10.0;
    cd->n_tips = 1;
    snprintf(cd->tips[0].id, sizeof cd->tips[0].id, "tip");
    cd->tips[0].frame = 2;
    cd->tips[0].offset = v3(8.0, 0, 0);
    cd->radius_axis = 0;
    double q[SIM_MAX_AXES] = {0, 0.6, -1.2, 0};
    vec3 tip = {0, 0, 0};
    xform f = sim_kin_frame_at(s, c, q, 0, 2);
    tip = v3(f.r[0] * 8.0 + f.p.x, f.r[3] * 8.0 + f.p.y, f.r[6] * 8.0 + f.p.z);
    int b = fx_body(s, BODY_LOAD, 10000, v3(0.3, 0.3, 0.3), v3(tip.x, tip.y, tip.z - 10));
    fx_hoist_rope(s, c, 3, b, v3(0, 0, 0), tip, fx_wire_ea(0.025));
    s->ropes[0].damping_ratio = 0.05;
    *tip_out = tip;
    *load_out = b;
    return c;
}

static void test_crane_heave_compensation_keeps_the_tip_within_1_mm(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    vec3 tip0;
    int b;
    int c = knuckle_on_deck(s, &tip0, &b);
    s->heave_comp = HEAVE_COMP_CRANE;
    world *w = world_create(s);
    world_inputs in = {0};
    /* The wave is at full heave speed at t = 0, so the first second includes the
     * engagement transient (joints accelerating within their limits); reported apart. */
    double worst = 0, engage = 0;
    while (world_get_state(w)->t < 30.0) {
        world_step(w, &in, s->dt);
        double e = fx_dist(world_tip_position(w, c, 0), tip0);
        if (world_get_state(w)->t < 1.0)
            engage = fmax(engage, e);
        else
            worst = fmax(worst, e);
    }
    printf("crane compensation: engagement transient %.3f mm\n", 1e3 * engage);
    /* And the same crane without compensation moves with the wave. */
    world_set_heave_comp(w, HEAVE_COMP_OFF, 0);
    world_reset(w);
    world_set_heave_comp(w, HEAVE_COMP_OFF, 0);
    double moved = 0;
    while (world_get_state(w)->t < 30.0) {
        world_step(w, &in, s->dt);
        moved = fmax(moved, fx_dist(world_tip_position(w, c, 0), tip0));
    }
    printf("crane compensation: tip within %.4f mm of still (uncompensated: %.3f m)\n", 1e3 * worst,
           moved);
    assert_le(fmax(worst, engage), 1e-3);
    assert_ge(moved, 0.9);
    world_destroy(w);
    free(s);
}

static void test_winch_heave_compensation_with_lag_keeps_the_load_within_15_cm(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    vec3 tip0;
    int b;
    knuckle_on_deck(s, &tip0, &b);
    s->heave_comp = HEAVE_COMP_WINCH;
    s->winch_comp_lag_s = 0.1;
    s->sway_damping_ratio = 0.002;
    world *w = world_create(s);
    world_inputs in = {0};
    double z0 = world_get_state(w)->body[b].x.z, worst = 0;
    while (world_get_state(w)->t < 60.0) {
        world_step(w, &in, s->dt);
        worst = fmax(worst, fabs(world_get_state(w)->body[b].x.z - z0));
    }
    printf("winch compensation, 0.1 s lag: load within %.3f m of still\n", worst);
    assert_le(worst, 0.15);
    world_destroy(w);
    free(s);
}

static void test_steady_wind_deflects_a_hanging_load_by_atan_drag_over_weight(void **state)
{
    (void)state;
    const double speeds[] = {10, 20};
    for (int k = 0; k < 2; k++) {
        scenario *s = calloc(1, sizeof *s);
        fx_defaults(s);
        s->sway_damping_ratio = 0.2;
        s->wind.speed_mps = speeds[k];
        s->wind.direction_rad = M_PI / 2; /* blowing towards +y */
        vec3 tip = {0, 0, 60};
        int c = fx_fixed_crane(s, tip);
        /* A 4 m x 2 m x 2 m panel, 2 t: drag area across +y is 4 m x 2 m. */
        int b = fx_body(s, BODY_LOAD, 2000, v3(2.0, 1.0, 1.0), v3(0, 0, 40));
        s->bodies[b].drag_cd = 1.2;
        fx_hoist_rope(s, c, 0, b, v3(0, 0, 0), tip, fx_wire_ea(0.02));
        world *w = world_create(s);
        world_inputs in = {0};
        double sum = 0;
        int n = 0;
        while (world_get_state(w)->t < 90.0) {
            world_step(w, &in, s->dt);
            if (world_get_state(w)->t > 60.0) {
                vec3 d;
                rope_angle(w, c, b, &d);
                sum += atan2(-d.y, d.z);
                n++;
            }
        }
        double drag = 0.5 * s->wind.air_density * 1.2 * (4.0 * 2.0) * speeds[k] * speeds[k];
        double ref = atan(drag / (2000 * s->gravity)), got = sum / n;
        printf("wind %.0f m/s: deflection %.5f rad, atan(D/mg) %.5f rad, err %.3f %%\n", speeds[k],
               got, ref, 100 * fabs(got - ref) / ref);
        assert_near(got, ref, 0.01 * ref);
        world_destroy(w);
        free(s);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_steady_trolley_acceleration_gives_mean_sway_atan_a_over_g),
        cmocka_unit_test(test_steady_slewing_gives_the_conical_pendulum_angle),
        cmocka_unit_test(test_steady_wind_deflects_a_hanging_load_by_atan_drag_over_weight),
        cmocka_unit_test(test_crane_heave_compensation_keeps_the_tip_within_1_mm),
        cmocka_unit_test(test_winch_heave_compensation_with_lag_keeps_the_load_within_15_cm),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
