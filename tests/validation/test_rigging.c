/*
 * test_rigging.c: the hook block, its rotator and the slings, and the sway damping of a hook
 * with a slung load.
 *  - the s4 module is picked from its trailer and the rotator turns it to a commanded
 *    heading of 90 degrees, where it settles                                  +-3 deg
 *  - the hook block itself follows the rotator (it turns about its vertical axis)  +-1 deg
 *  - a sling longer than its span keeps its length and carries no tension until it is taut;
 *    then it carries the load's weight                                       exactly 0; +-2 %
 *  - each pendulum mode of a hook with a slung load decays at the set damping ratio, the
 *    modes and frequencies from a linearised 2-DOF modal analysis done here       +-10 %
 *  - the same for a box slung to its four top corners (seed 000's rigid lower element), in
 *    both planes, modes from seed 000 eq. 18 with the box's inertia                +-10 %
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include <stdlib.h>

#include "../support/fixtures.h"

static double wrap_deg(double a)
{
    return a - 360.0 * floor((a + 180.0) / 360.0);
}

static double heading_deg(quat q)
{
    vec3 x = sim_qrot(q, v3(1, 0, 0));
    return atan2(x.y, x.x) / SIM_DEG;
}

static void test_the_rotator_turns_the_s4_module_to_a_commanded_heading(void **state)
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
    int c = scenario_find_crane(s, "LR1600"), b = scenario_find_body(s, "module");
    int h = scenario_find_body(s, "load_block");
    int hoist = scenario_find_axis(&s->cranes[c], "hoist");
    int rot = scenario_find_axis(&s->cranes[c], "rigging");
    assert_int_ge(b, 0);
    assert_int_ge(h, 0);
    assert_int_ge(rot, 0);
    double z0 = world_get_state(w)->body[b].x.z;
    world_inputs in = {0};
    /* Pick it from the trailer: hoist until the module is 1.5 m up. */
    while (world_get_state(w)->body[b].x.z < z0 + 1.5 && world_get_state(w)->t < 60)
        in.crane[c].lever[hoist] = -1, world_step(w, &in, s->dt);
    in.crane[c].lever[hoist] = 0;
    assert_near(world_get_state(w)->body[b].support_n, 0.0, 1e-9);
    /* The operator's command: 90 degrees on the rotator, approached gently (the lever in
     * proportion to what is left, at most a fifth) so the module is not set swinging. */
    const double target = 90.0;
    double t_end = world_get_state(w)->t + 150.0;
    while (world_get_state(w)->t < t_end) {
        double left = target - world_get_state(w)->crane[c].q[rot] / SIM_DEG;
        double lever = 0.05 * left;
        in.crane[c].lever[rot] = lever > 0.2 ? 0.2 : lever < -0.2 ? -0.2 : lever;
        world_step(w, &in, s->dt);
    }
    const world_state *st = world_get_state(w);
    double yaw = heading_deg(st->body[b].q), hook_yaw = heading_deg(st->body[h].q);
    double axis = st->crane[c].q[rot] / SIM_DEG;
    printf("rotator: axis %.2f deg, hook block %.2f deg, module %.2f deg (target %.0f +- 3), "
           "module turning %.4f rad/s\n",
           axis, hook_yaw, yaw, target, sim_v3len(st->body[b].w));
    assert_near(axis, target, 0.5);
    assert_near(wrap_deg(hook_yaw - axis), 0.0, 1.0);
    assert_near(wrap_deg(yaw - target), 0.0, 3.0);
    assert_near(sim_v3len(st->body[b].w), 0.0, 0.05);
    world_destroy(w);
    free(s);
}

static void test_a_slack_sling_carries_nothing_until_it_is_taut(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    s->ground_z = 0;
    vec3 tip = {0, 0, 30};
    int c = fx_fixed_crane(s, tip);
    s->cranes[c].axes[0].v_max = 0.5;
    int b = fx_body(s, BODY_LOAD, 2000, v3(0.5, 0.5, 0.5), v3(0, 0, 0.5));
    int h = fx_body(s, BODY_HOOK, 200, v3(0.2, 0, 0), v3(0, 0, 4.0));
    fx_hoist_rope(s, c, 0, h, v3(0, 0, 0), tip, fx_wire_ea(0.02));
    int r =
        fx_rope(s, ROPE_SLING, fx_at(h, v3(0, 0, 0)), fx_at(b, v3(0, 0, 0.5)), fx_wire_ea(0.02));
    const double span = 3.0, given = 3.6;
    s->ropes[r].length0 = given;
    s->ropes[r].length_given = 1;
    for (int i = 0; i < s->n_ropes; i++)
        s->ropes[i].damping_ratio = 0.05; /* the loader's default, so the pick's bounce dies */
    world *w = world_create(s);
    assert_non_null(w);
    /* The prestretch solved the hoist rope for the hook alone and left the sling alone. */
    assert_dbl_eq(world_get_state(w)->rope[r].length0_m, given);
    assert_dbl_eq(world_get_state(w)->rope[r].tension_n, 0.0);
    assert_near(world_get_state(w)->rope[0].tension_n, 200 * s->gravity, 0.01 * 200 * s->gravity);
    world_inputs in = {0};
    in.crane[c].lever[0] = -0.2; /* hoist up at 0.1 m/s */
    int slack_steps = 0;
    double taut_at = -1;
    while (world_get_state(w)->t < 20.0) {
        world_step(w, &in, s->dt);
        const world_state *st = world_get_state(w);
        if (st->rope[r].length_m < given) {
            assert_dbl_eq(st->rope[r].tension_n, 0.0);
            slack_steps++;
        } else if (taut_at < 0) {
            taut_at = st->t;
        }
    }
    in.crane[c].lever[0] = 0;
    for (int i = 0; i < fx_steps(s, 10.0); i++)
        world_step(w, &in, s->dt);
    const world_state *st = world_get_state(w);
    double mg = 2000 * s->gravity;
    printf("slack sling: %.1f m span, %.1f m long; slack for %d steps, taut at t = %.2f s "
           "(hoisting 0.1 m/s: %.2f s expected), then %.1f N (m g %.1f), load %.3f m up\n",
           span, given, slack_steps, taut_at, (given - span) / 0.1, st->rope[r].tension_n, mg,
           st->body[b].x.z - 0.5);
    assert_int_gt(slack_steps, fx_steps(s, 5.0));
    assert_near(taut_at, (given - span) / 0.1, 0.5);
    assert_dbl_eq(st->rope[r].length0_m, given);
    assert_near(st->rope[r].tension_n, mg, 0.02 * mg);
    assert_gt(st->body[b].x.z, 0.5 + 0.5);
    world_destroy(w);
    free(s);
}

static void test_a_slack_sling_on_a_hung_load_lets_it_drop_until_taut(void **state)
{
    (void)state;
    /* A load in the air on a sling 0.2 m longer than its span: the prestretch, which makes a
     * sling without a given length carry the load where it is, keeps this one slack, so the
     * load falls freely (z = z0 - g t^2 / 2) until the sling is taut. */
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    vec3 tip = {0, 0, 30};
    int c = fx_fixed_crane(s, tip);
    int h = fx_body(s, BODY_HOOK, 200, v3(0.2, 0, 0), v3(0, 0, 20.0));
    int b = fx_body(s, BODY_LOAD, 2000, v3(0.5, 0.5, 0.5), v3(0, 0, 16.5));
    s->bodies[b].drag_cd = 0;
    fx_hoist_rope(s, c, 0, h, v3(0, 0, 0), tip, fx_wire_ea(0.02));
    int r =
        fx_rope(s, ROPE_SLING, fx_at(h, v3(0, 0, 0)), fx_at(b, v3(0, 0, 0.5)), fx_wire_ea(0.02));
    s->ropes[r].length0 = 3.2; /* span 3.0 m */
    s->ropes[r].length_given = 1;
    world *w = world_create(s);
    assert_non_null(w);
    assert_dbl_eq(world_get_state(w)->rope[r].length0_m, 3.2);
    assert_dbl_eq(world_get_state(w)->rope[r].tension_n, 0.0);
    world_inputs in = {0};
    double t_fall = sqrt(2 * 0.2 / s->gravity); /* 0.202 s to fall 0.2 m */
    while (world_get_state(w)->t < 0.9 * t_fall) {
        world_step(w, &in, s->dt);
        assert_dbl_eq(world_get_state(w)->rope[r].tension_n, 0.0);
    }
    double t = world_get_state(w)->t, z = world_get_state(w)->body[b].x.z;
    printf("slack sling on a hung load: after %.3f s the load fell %.4f m (free fall %.4f m)\n", t,
           16.5 - z, 0.5 * s->gravity * t * t);
    assert_near(16.5 - z, 0.5 * s->gravity * t * t, 0.002);
    world_destroy(w);
    free(s);
}

/* Linearised 2-DOF hook (m1 on L1) and load (m2 on L2) as point masses, sideways
 * displacements x1, x2: M = diag(m1, m2), K = g [(m1 + m2) / L1 + m2 / L2, -m2 / L2;
 * -m2 / L2, m2 / L2]. Eigenvalues lam (ascending) and M-normalisable shapes phi[mode][dof]. */
static void modes_2dof(double m1, double m2, double L1, double L2, double g, double *lam,
                       double phi[2][2])
{
    double k11 = g * ((m1 + m2) / L1 + m2 / L2), k12 = -g * m2 / L2, k22 = g * m2 / L2;
    /* det(K - lam M) = 0: m1 m2 lam^2 - (k11 m2 + k22 m1) lam + (k11 k22 - k12^2) = 0 */
    double a = m1 * m2, bq = -(k11 * m2 + k22 * m1), cq = k11 * k22 - k12 * k12;
    double disc = sqrt(bq * bq - 4 * a * cq);
    lam[0] = (-bq - disc) / (2 * a);
    lam[1] = (-bq + disc) / (2 * a);
    for (int i = 0; i < 2; i++) {
        phi[i][0] = 1.0;
        phi[i][1] = (lam[i] * m1 - k11) / k12;
    }
}

/* The peaks of a decaying modal coordinate, fed one sample a step, and the damping ratio
 * from their logarithmic decrement. */
typedef struct {
    double peaks[64];
    int n;
    double prev2, prev1;
} peak_track;

static void peak_feed(peak_track *p, double q)
{
    if (p->prev1 > p->prev2 && p->prev1 >= q && p->prev1 > 0 && p->n < 64)
        p->peaks[p->n++] = p->prev1;
    p->prev2 = p->prev1;
    p->prev1 = q;
}

static double peak_ratio(const peak_track *p)
{
    assert_int_ge(p->n, 6);
    double delta = log(p->peaks[0] / p->peaks[p->n - 1]) / (p->n - 1);
    return delta / sqrt(4 * M_PI * M_PI + delta * delta);
}

/* Released in one mode shape, the modal coordinate q = phi^T M x / phi^T M phi decays as
 * exp(-zeta w t); zeta from the logarithmic decrement of its peaks. */
static double measured_ratio(double m1, double m2, double L1, double L2, double zeta, int mode,
                             double *omega_out)
{
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    s->sway_damping_ratio = zeta;
    double g = s->gravity, lam[2], phi[2][2];
    modes_2dof(m1, m2, L1, L2, g, lam, phi);
    double wn = sqrt(lam[mode]);
    *omega_out = wn;
    /* Small angles, the linear limit: neither rope more than 0.005 rad out of plumb (at
     * 0.02 rad a short sling's fast mode already trades energy with the slow one). */
    double a = 0.005 / fmax(fabs(phi[mode][0]) / L1, fabs(phi[mode][1] - phi[mode][0]) / L2);
    double x1 = a * phi[mode][0], x2 = a * phi[mode][1];
    vec3 tip = {0, 0, 200};
    int c = fx_fixed_crane(s, tip);
    vec3 hook = {x1, 0, tip.z - sqrt(L1 * L1 - x1 * x1)};
    vec3 load = {x2, 0, hook.z - sqrt(L2 * L2 - (x2 - x1) * (x2 - x1))};
    int h = fx_body(s, BODY_HOOK, m1, v3(0.3, 0, 0), hook);
    int b = fx_body(s, BODY_LOAD, m2, v3(0.2, 0.2, 0.2), load);
    s->bodies[h].drag_cd = 0;
    s->bodies[b].drag_cd = 0;
    fx_hoist_rope(s, c, 0, h, v3(0, 0, 0), tip, fx_wire_ea(0.03));
    /* One sling to the load's centre of mass: the load does not turn, a point mass. */
    fx_rope(s, ROPE_SLING, fx_at(h, v3(0, 0, 0)), fx_at(b, v3(0, 0, 0)), fx_wire_ea(0.03));
    world *w = world_create(s);
    assert_non_null(w);
    double T = 2 * M_PI / wn,
           norm = m1 * phi[mode][0] * phi[mode][0] + m2 * phi[mode][1] * phi[mode][1];
    int periods = 12;
    peak_track pk = {0};
    world_inputs in = {0};
    while (world_get_state(w)->t < periods * T && pk.n < 64) {
        world_step(w, &in, s->dt);
        const world_state *st = world_get_state(w);
        peak_feed(&pk, (m1 * phi[mode][0] * st->body[h].x.x + m2 * phi[mode][1] * st->body[b].x.x) /
                           norm);
    }
    world_destroy(w);
    free(s);
    return peak_ratio(&pk);
}

static void test_each_mode_of_a_hook_and_load_gets_the_set_damping_ratio(void **state)
{
    (void)state;
    /* Hook and load masses and lengths spanning s0..s4; the issue measured 19-70 % of the
     * ratio for mode 1 and 146-225 % for mode 2 with a hook-only damper. */
    const double cases[][4] = {
        {500, 4000, 20.0, 3.5},   {2000, 2000, 8.0, 3.0}, {300, 10000, 35.0, 4.4},
        {3200, 48000, 20.0, 9.0}, {600, 8000, 12.0, 2.0},
    };
    const double zeta = 0.02;
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++)
        for (int mode = 0; mode < 2; mode++) {
            double wn;
            double z =
                measured_ratio(cases[k][0], cases[k][1], cases[k][2], cases[k][3], zeta, mode, &wn);
            printf("hook %.0f kg on %.1f m, load %.0f kg on %.1f m, mode %d (%.4f rad/s): zeta "
                   "%.5f, set %.5f (%.1f %%)\n",
                   cases[k][0], cases[k][2], cases[k][1], cases[k][3], mode + 1, wn, z, zeta,
                   100 * z / zeta);
            assert_near(z, zeta, 0.10 * zeta);
        }
}

/* Seed 000 eq. 18 for a hook (m1 on L1) and a box (m2, inertia I about the axis normal to
 * the swing) slung to its top corners, one rigid pendulum L2 from the hook to its centre:
 * M = [(m1 + m2) L1^2, m2 L1 L2; m2 L1 L2, I + m2 L2^2], K = diag((m1 + m2) g L1, m2 g L2)
 * in the rope's and the bridle's angles. Eigenvalues lam (ascending), shapes phi[mode][dof]. */
static void modes_seed000(double m1, double m2, double L1, double L2, double I, double g,
                          double *lam, double phi[2][2], double Mm[2][2])
{
    Mm[0][0] = (m1 + m2) * L1 * L1;
    Mm[0][1] = Mm[1][0] = m2 * L1 * L2;
    Mm[1][1] = I + m2 * L2 * L2;
    double K11 = (m1 + m2) * g * L1, K22 = m2 * g * L2;
    double a = Mm[0][0] * Mm[1][1] - Mm[0][1] * Mm[0][1];
    double b = -(K11 * Mm[1][1] + K22 * Mm[0][0]), c = K11 * K22;
    double disc = sqrt(b * b - 4 * a * c);
    lam[0] = (-b - disc) / (2 * a);
    lam[1] = (-b + disc) / (2 * a);
    for (int i = 0; i < 2; i++) {
        /* (K11 - lam M11) th1 - lam M12 th2 = 0 */
        phi[i][0] = lam[i] * Mm[0][1];
        phi[i][1] = K11 - lam[i] * Mm[0][0];
        double n = fmax(fabs(phi[i][0]), fabs(phi[i][1]));
        phi[i][0] /= n;
        phi[i][1] /= n;
    }
}

/* The box of seed 000's configurations on four legs to its top corners, released in one mode
 * shape in the x-z plane (plane_y 0) or the y-z plane; the modal coordinate
 * q = phi^T M th / phi^T M phi of the angles th = (rope, bridle) decays as exp(-zeta w t). */
static double measured_ratio_box(const double *cfg, int plane_y, double zeta, int mode,
                                 double *omega_out)
{
    double m1 = cfg[0], m2 = cfg[1], L1 = cfg[2], hx = cfg[3], hy = cfg[4], hz = cfg[5];
    double L2 = cfg[6] + hz;
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    s->sway_damping_ratio = zeta;
    double g = s->gravity, lam[2], phi[2][2], Mm[2][2];
    vec3 inertia = v3(m2 * (4 * hy * hy + 4 * hz * hz) / 12, m2 * (4 * hx * hx + 4 * hz * hz) / 12,
                      m2 * (4 * hx * hx + 4 * hy * hy) / 12);
    modes_seed000(m1, m2, L1, L2, plane_y ? inertia.x : inertia.y, g, lam, phi, Mm);
    double wn = sqrt(lam[mode]);
    *omega_out = wn;
    double eps = 0.004 / fmax(fabs(phi[mode][0]), fabs(phi[mode][1]));
    double th1 = eps * phi[mode][0], th2 = eps * phi[mode][1];
    vec3 tip = {0, 0, 200};
    int c = fx_fixed_crane(s, tip);
    vec3 dir = plane_y ? v3(0, 1, 0) : v3(1, 0, 0);
    vec3 hook = {dir.x * L1 * sin(th1), dir.y * L1 * sin(th1), tip.z - L1 * cos(th1)};
    vec3 com = {hook.x + dir.x * L2 * sin(th2), hook.y + dir.y * L2 * sin(th2),
                hook.z - L2 * cos(th2)};
    int h = fx_body(s, BODY_HOOK, m1, v3(0.3, 0, 0), hook);
    int b = fx_body(s, BODY_LOAD, m2, v3(hx, hy, hz), com);
    s->bodies[h].drag_cd = 0;
    s->bodies[b].drag_cd = 0;
    s->bodies[b].inertia = inertia;
    if (plane_y)
        s->bodies[b].roll = th2;
    else
        s->bodies[b].pitch = -th2;
    fx_hoist_rope(s, c, 0, h, v3(0, 0, 0), tip, fx_wire_ea(0.03));
    for (int i = 0; i < 4; i++) {
        vec3 corner = {(i & 1) ? hx : -hx, (i & 2) ? hy : -hy, hz};
        fx_rope(s, ROPE_SLING, fx_at(h, v3(0, 0, 0)), fx_at(b, corner), fx_wire_ea(0.03));
    }
    world *w = world_create(s);
    assert_non_null(w);
    double T = 2 * M_PI / wn;
    double Mphi[2] = {Mm[0][0] * phi[mode][0] + Mm[0][1] * phi[mode][1],
                      Mm[1][0] * phi[mode][0] + Mm[1][1] * phi[mode][1]};
    double norm = phi[mode][0] * Mphi[0] + phi[mode][1] * Mphi[1];
    peak_track pk = {0};
    world_inputs in = {0};
    while (world_get_state(w)->t < 12 * T && pk.n < 64) {
        world_step(w, &in, s->dt);
        const world_state *st = world_get_state(w);
        vec3 xh = st->body[h].x, xb = st->body[b].x;
        double a1 = plane_y ? atan2(xh.y, tip.z - xh.z) : atan2(xh.x, tip.z - xh.z);
        double a2 = plane_y ? atan2(xb.y - xh.y, xh.z - xb.z) : atan2(xb.x - xh.x, xh.z - xb.z);
        peak_feed(&pk, (Mphi[0] * a1 + Mphi[1] * a2) / norm);
    }
    world_destroy(w);
    free(s);
    return peak_ratio(&pk);
}

static void test_each_mode_of_a_box_slung_to_its_corners_gets_the_set_damping_ratio(void **state)
{
    (void)state;
    /* test_pendulum's seed 000 configurations: m1, m2, L1, the box's half sizes, the legs'
     * height. Before the bridle's inertia was in the damping: mode 2 had 51-75 %. */
    const double cases[][7] = {
        {500, 4000, 20.0, 3.0, 1.0, 0.5, 3.0},
        {2000, 2000, 8.0, 1.0, 1.0, 1.0, 2.0},
        {300, 10000, 35.0, 6.0, 0.4, 0.4, 4.0},
        {3200, 48000, 20.0, 2.5, 2.5, 2.0, 5.0},
    };
    const double zeta = 0.02;
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++)
        for (int plane = 0; plane < 2; plane++)
            for (int mode = 0; mode < 2; mode++) {
                double wn, z = measured_ratio_box(cases[k], plane, zeta, mode, &wn);
                printf("hook %.0f kg on %.1f m, box %.0f kg %.1f x %.1f x %.1f m on %.1f m legs, "
                       "%s plane, mode %d (%.4f rad/s): zeta %.5f, set %.5f (%.1f %%)\n",
                       cases[k][0], cases[k][2], cases[k][1], 2 * cases[k][3], 2 * cases[k][4],
                       2 * cases[k][5], cases[k][6], plane ? "y-z" : "x-z", mode + 1, wn, z, zeta,
                       100 * z / zeta);
                assert_near(z, zeta, 0.10 * zeta);
            }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_rotator_turns_the_s4_module_to_a_commanded_heading),
        cmocka_unit_test(test_a_slack_sling_carries_nothing_until_it_is_taut),
        cmocka_unit_test(test_a_slack_sling_on_a_hung_load_lets_it_drop_until_taut),
        cmocka_unit_test(test_each_mode_of_a_hook_and_load_gets_the_set_damping_ratio),
        cmocka_unit_test(test_each_mode_of_a_box_slung_to_its_corners_gets_the_set_damping_ratio),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
