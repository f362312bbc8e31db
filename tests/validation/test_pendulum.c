/*
 * test_pendulum.c: the suspended system against closed-form and linearised references.
 *  - single pendulum small-angle period vs 2 pi sqrt(L/g)                      <= 0.1 %
 *  - hook + load double pendulum periods vs the generalised eigenvalues of
 *    seed 000 eq. 18 (computed here), in the jib plane and across it           <= 0.5 %
 *  - free decay reproduces the Caughey damping ratio (seed 000 eq. 20)          +-10 %
 *  - undamped, no input, 10 simulated minutes: energy drift                     <= 0.1 %
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include <stdlib.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#include "../support/fixtures.h"

/* Times of upward zero crossings of a sampled signal, linearly interpolated. */
typedef struct {
    double t[4096];
    int n;
    double prev_v, prev_t;
    int have_prev;
} crossings;

static void cross_feed(crossings *c, double t, double v)
{
    if (c->have_prev && c->prev_v < 0 && v >= 0 && c->n < 4096)
        c->t[c->n++] = c->prev_t + (t - c->prev_t) * (-c->prev_v) / (v - c->prev_v);
    c->prev_v = v;
    c->prev_t = t;
    c->have_prev = 1;
}

static double cross_period(const crossings *c)
{
    assert_int_ge(c->n, 3);
    return (c->t[c->n - 1] - c->t[0]) / (c->n - 1);
}

static void test_single_pendulum_small_angle_period_matches_2pi_sqrt_L_over_g(void **state)
{
    (void)state;
    const double lengths[] = {2.0, 10.0, 40.0};
    for (int k = 0; k < 3; k++) {
        double L = lengths[k], th0 = 0.01;
        scenario *s = calloc(1, sizeof *s);
        fx_defaults(s);
        vec3 tip = {0, 0, 100};
        int c = fx_fixed_crane(s, tip);
        int b = fx_body(s, BODY_LOAD, 2000, v3(0.05, 0.05, 0.05),
                        v3(L * sin(th0), 0, 100 - L * cos(th0)));
        fx_hoist_rope(s, c, 0, b, v3(0, 0, 0), tip, fx_wire_ea(0.02));
        world *w = world_create(s);
        assert_non_null(w);
        crossings cr = {0};
        world_inputs in = {0};
        double T_ref = 2 * M_PI * sqrt(L / s->gravity);
        while (world_get_state(w)->t < 12 * T_ref) {
            world_step(w, &in, s->dt);
            cross_feed(&cr, world_get_state(w)->t, world_get_state(w)->body[b].x.x);
        }
        double T = cross_period(&cr);
        double err = fabs(T - T_ref) / T_ref;
        printf("single pendulum L=%.1f m: T=%.6f s ref=%.6f s err=%.4f %%\n", L, T, T_ref,
               100 * err);
        assert_le(err, 0.001);
        world_destroy(w);
        free(s);
    }
}

/* Seed 000 eq. 18: M = [(m1+m2)L1^2, m2 L1 L2; m2 L1 L2, I + m2 L2^2],
 * K = diag((m1+m2) g L1, m2 g L2). Returns omega^2 of both modes and their shapes. */
static void seed000_modes(double m1, double m2, double L1, double L2, double I, double g,
                          double lam[2], double shape[2][2])
{
    double M11 = (m1 + m2) * L1 * L1, M12 = m2 * L1 * L2, M22 = I + m2 * L2 * L2;
    double K11 = (m1 + m2) * g * L1, K22 = m2 * g * L2;
    double a = M11 * M22 - M12 * M12, b = -(K11 * M22 + K22 * M11), c = K11 * K22;
    double disc = sqrt(b * b - 4 * a * c);
    lam[0] = (-b - disc) / (2 * a);
    lam[1] = (-b + disc) / (2 * a);
    for (int i = 0; i < 2; i++) {
        /* (K11 - lam M11) th1 - lam M12 th2 = 0 */
        shape[i][0] = lam[i] * M12;
        shape[i][1] = K11 - lam[i] * M11;
        double n = fmax(fabs(shape[i][0]), fabs(shape[i][1]));
        shape[i][0] /= n;
        shape[i][1] /= n;
    }
}

/* Hook block on the hoist rope, a box load on four sling legs to its top corners: the
 * legs make hook and load one rigid pendulum below the hook, as in seed 000's model. */
static void run_double(double m1, double m2, double L1, double hx, double hy, double hz,
                       double leg_h, int plane_y)
{
    double g = 9.80665;
    double L2 = leg_h + hz; /* hook to the load's centre of mass */
    /* Inertia about the axis normal to the swing plane. */
    double I =
        plane_y ? m2 * (4 * hy * hy + 4 * hz * hz) / 12 : m2 * (4 * hx * hx + 4 * hz * hz) / 12;
    double lam[2], shape[2][2];
    seed000_modes(m1, m2, L1, L2, I, g, lam, shape);
    for (int mode = 0; mode < 2; mode++) {
        double eps = 0.004;
        double th1 = eps * shape[mode][0], th2 = eps * shape[mode][1];
        scenario *s = calloc(1, sizeof *s);
        fx_defaults(s);
        vec3 tip = {0, 0, 200};
        int c = fx_fixed_crane(s, tip);
        /* swing in x-z (plane_y = 0) or in y-z (plane_y = 1) */
        vec3 dir = plane_y ? v3(0, 1, 0) : v3(1, 0, 0);
        vec3 hook = {tip.x + dir.x * L1 * sin(th1), tip.y + dir.y * L1 * sin(th1),
                     tip.z - L1 * cos(th1)};
        vec3 com = {hook.x + dir.x * L2 * sin(th2), hook.y + dir.y * L2 * sin(th2),
                    hook.z - L2 * cos(th2)};
        int h = fx_body(s, BODY_HOOK, m1, v3(0.3, 0, 0), hook);
        int b = fx_body(s, BODY_LOAD, m2, v3(hx, hy, hz), com);
        s->bodies[b].inertia =
            v3(m2 * (4 * hy * hy + 4 * hz * hz) / 12, m2 * (4 * hx * hx + 4 * hz * hz) / 12,
               m2 * (4 * hx * hx + 4 * hy * hy) / 12);
        fx_hoist_rope(s, c, 0, h, v3(0, 0, 0), tip, fx_wire_ea(0.03));
        /* The load turns with the lower bar (seed 000's rigid lower element). */
        if (plane_y)
            s->bodies[b].roll = th2;
        else
            s->bodies[b].pitch = -th2;
        for (int i = 0; i < 4; i++) {
            vec3 corner = {(i & 1) ? hx : -hx, (i & 2) ? hy : -hy, hz};
            fx_rope(s, ROPE_SLING, fx_at(h, v3(0, 0, 0)), fx_at(b, corner), fx_wire_ea(0.03));
        }
        world *w = world_create(s);
        assert_non_null(w);
        crossings cr = {0};
        world_inputs in = {0};
        double T_ref = 2 * M_PI / sqrt(lam[mode]);
        while (world_get_state(w)->t < 25 * T_ref) {
            world_step(w, &in, s->dt);
            const world_state *ws = world_get_state(w);
            double x = plane_y ? ws->body[h].x.y : ws->body[h].x.x;
            cross_feed(&cr, ws->t, x);
        }
        double T = cross_period(&cr);
        double err = fabs(T - T_ref) / T_ref;
        printf("double pendulum m1=%.0f m2=%.0f L1=%.1f L2=%.2f I=%.0f plane=%s mode %d: "
               "T=%.5f s ref=%.5f s err=%.3f %%\n",
               m1, m2, L1, L2, I, plane_y ? "y-z" : "x-z", mode + 1, T, T_ref, 100 * err);
        assert_le(err, 0.005);
        world_destroy(w);
        free(s);
    }
}

static void test_double_pendulum_periods_match_seed000_eq18_eigenvalues(void **state)
{
    (void)state;
    run_double(500, 4000, 20.0, 3.0, 1.0, 0.5, 3.0, 0);
    run_double(500, 4000, 20.0, 3.0, 1.0, 0.5, 3.0, 1);
    run_double(2000, 2000, 8.0, 1.0, 1.0, 1.0, 2.0, 0);
    run_double(300, 10000, 35.0, 6.0, 0.4, 0.4, 4.0, 0);
}

static void test_free_decay_reproduces_the_damping_ratio(void **state)
{
    (void)state;
    const double zetas[] = {0.002, 0.02};
    for (int k = 0; k < 2; k++) {
        scenario *s = calloc(1, sizeof *s);
        fx_defaults(s);
        s->sway_damping_ratio = zetas[k];
        double L = 15.0, th0 = 0.05;
        vec3 tip = {0, 0, 100};
        int c = fx_fixed_crane(s, tip);
        int b = fx_body(s, BODY_LOAD, 5000, v3(0.05, 0.05, 0.05),
                        v3(L * sin(th0), 0, 100 - L * cos(th0)));
        fx_hoist_rope(s, c, 0, b, v3(0, 0, 0), tip, fx_wire_ea(0.02));
        world *w = world_create(s);
        world_inputs in = {0};
        double omega = sqrt(s->gravity / L), T = 2 * M_PI / omega;
        int n_periods = k == 0 ? 40 : 10;
        /* Peak amplitudes per period. */
        double peak_first = 0, peak_last = 0, cur = 0;
        int period = 0;
        double next = T;
        while (world_get_state(w)->t < (n_periods + 1) * T) {
            world_step(w, &in, s->dt);
            const world_state *ws = world_get_state(w);
            cur = fmax(cur, fabs(ws->body[b].x.x));
            if (ws->t >= next) {
                if (period == 0)
                    peak_first = cur;
                peak_last = cur;
                period++;
                cur = 0;
                next += T;
            }
        }
        double delta = log(peak_first / peak_last) / (period - 1);
        double zeta = delta / sqrt(4 * M_PI * M_PI + delta * delta);
        printf("free decay: zeta set %.4f measured %.5f over %d periods\n", zetas[k], zeta,
               period - 1);
        assert_near(zeta, zetas[k], 0.10 * zetas[k]);
        world_destroy(w);
        free(s);
    }
}

static void test_undamped_energy_drift_over_ten_minutes_is_under_a_tenth_of_a_percent(void **state)
{
    (void)state;
    scenario *s = calloc(1, sizeof *s);
    fx_defaults(s);
    s->wind.air_density = 0; /* no air: nothing dissipates */
    vec3 tip = {0, 0, 100};
    int c = fx_fixed_crane(s, tip);
    double L1 = 12.0, th = 0.15;
    vec3 hook = {L1 * sin(th), 0.3, 100 - L1 * cos(th)};
    int h = fx_body(s, BODY_HOOK, 600, v3(0.3, 0, 0), hook);
    int b = fx_body(s, BODY_LOAD, 3000, v3(2.0, 0.6, 0.4), v3(hook.x + 0.5, hook.y, hook.z - 3.4));
    fx_hoist_rope(s, c, 0, h, v3(0, 0, 0), tip, fx_wire_ea(0.025));
    for (int i = 0; i < 4; i++) {
        vec3 corner = {(i & 1) ? 2.0 : -2.0, (i & 2) ? 0.6 : -0.6, 0.4};
        fx_rope(s, ROPE_SLING, fx_at(h, v3(0, 0, 0)), fx_at(b, corner), fx_wire_ea(0.025));
    }
    world *w = world_create(s);
    world_inputs in = {0};
    /* Energy relative to the lowest possible potential, so the figure means something. */
    double e0 = world_energy(w);
    double zmin = 100 - L1 - 3.4 - 0.5;
    double ref = e0 - (600 + 3000) * s->gravity * zmin;
    double worst = 0;
    while (world_get_state(w)->t < 600.0) {
        world_step(w, &in, s->dt);
        worst = fmax(worst, fabs(world_energy(w) - e0));
    }
    printf("energy: swing energy %.1f J, worst deviation %.4f J (%.5f %%)\n", ref, worst,
           100 * worst / ref);
    assert_le(worst / ref, 0.001);
    world_destroy(w);
    free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_single_pendulum_small_angle_period_matches_2pi_sqrt_L_over_g),
        cmocka_unit_test(test_double_pendulum_periods_match_seed000_eq18_eigenvalues),
        cmocka_unit_test(test_free_decay_reproduces_the_damping_ratio),
        cmocka_unit_test(test_undamped_energy_drift_over_ten_minutes_is_under_a_tenth_of_a_percent),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
