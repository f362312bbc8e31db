/*
 * test_wind.c: the wind profiles of common/wind.c against their closed forms.
 *
 * - The discrete gust against its formula (1 - cos rise, hold, 1 - cos fall), at points
 *   worked by hand.
 * - Turbulence: its variance against the Kaimal spectrum's closed-form integral over the
 *   generated band, sigma^2 [(1 + 6 f1 L/U)^(-2/3) - (1 + 6 f2 L/U)^(-2/3)] (IEC 61400-1
 *   annex B), estimated over many seeds; and the power in one band of its spectrum, from a
 *   DFT of a sampled record, against the same closed form over that band.
 * - Determinism: the same seed gives the same wind, another seed another one, and two worlds
 *   with turbulence stay bit-identical.
 * The reference values are computed here from the formulas, never from the code under test.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>

#include <cmocka.h>

#include "../support/asserts.h"
#include "sim.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* The Kaimal variance between f1 and f2 (Hz) for a = L / U (s): the closed form. */
static double kaimal_band(double sigma, double a, double f1, double f2)
{
    return sigma * sigma * (pow(1 + 6 * f1 * a, -2.0 / 3) - pow(1 + 6 * f2 * a, -2.0 / 3));
}

static void the_discrete_gust_follows_its_formula(void **state)
{
    (void)state;
    wind_def wd = {.speed_mps = 5, .gust_start_s = 5, .gust_rise_s = 2, .gust_peak_mps = 10,
                   .gust_duration_s = 10};
    /* By hand: P/2 (1 - cos(pi tau / r)). tau = 0.5: 5 (1 - cos 45 deg) = 1.4644661. */
    assert_near(wind_gust_eval(&wd, 5.5), 1.4644661, 1e-7);
    assert_near(wind_gust_eval(&wd, 6.0), 5.0, 1e-12);   /* half way up */
    assert_near(wind_gust_eval(&wd, 7.0), 10.0, 1e-12);  /* at the peak */
    assert_near(wind_gust_eval(&wd, 11.0), 10.0, 1e-12); /* held */
    assert_near(wind_gust_eval(&wd, 14.0), 5.0, 1e-12);  /* half way down */
    assert_near(wind_gust_eval(&wd, 14.5), 1.4644661, 1e-7);
    assert_dbl_eq(wind_gust_eval(&wd, 4.99), 0);
    assert_dbl_eq(wind_gust_eval(&wd, 15.01), 0);
    for (double t = 5; t <= 15; t += 0.0625) {
        double tau = t - 5, want;
        if (tau < 2)
            want = 5 * (1 - cos(M_PI * tau / 2));
        else if (tau > 8)
            want = 5 * (1 - cos(M_PI * (10 - tau) / 2));
        else
            want = 10;
        assert_near(wind_gust_eval(&wd, t), want, 1e-12);
    }
    /* Along the mean direction, added to the mean. */
    wd.direction_rad = M_PI / 2;
    vec3 u = wind_at(&wd, NULL, 8.0);
    assert_near(u.x, 0, 1e-12);
    assert_near(u.y, 15.0, 1e-12);
}

static void turbulence_has_the_kaimal_variance_of_its_band(void **state)
{
    (void)state;
    const double sigma = 2.0, L = 340.2, U = 10.0, a = L / U;
    wind_def wd = {.speed_mps = U, .turb_sigma_mps = sigma, .turb_length_m = L};
    /* 400 seeds x 50 instants 97 s apart (about three integral time scales L/U, so nearly
     * independent samples): 20,000 samples, a relative standard error of the variance near
     * sqrt(2 / 20000) = 1 %. Tolerance 4 %. */
    double sum2 = 0, sum = 0;
    int n = 0;
    for (uint32_t seed = 1; seed <= 400; seed++) {
        wd.turb_seed = seed;
        wind_turb wt;
        wind_turb_init(&wt, &wd);
        for (int i = 0; i < 50; i++) {
            double u = wind_turb_eval(&wt, 13.0 + 97.0 * i);
            sum += u;
            sum2 += u * u;
            n++;
        }
    }
    double var = sum2 / n, mean = sum / n;
    double want = kaimal_band(sigma, a, WIND_TURB_F_LO, WIND_TURB_F_HI);
    printf("turbulence variance %.4f (m/s)^2, Kaimal over [%.4g, %g] Hz %.4f, mean %.4f m/s\n", var,
           WIND_TURB_F_LO, WIND_TURB_F_HI, want, mean);
    assert_near(var, want, 0.04 * want);
    assert_near(mean, 0, 0.05 * sigma);
    /* The band holds most of the turbulence: sigma^2 over all frequencies is the whole. */
    assert_near(kaimal_band(sigma, a, 0, INFINITY), sigma * sigma, 1e-12);
}

static void turbulence_has_the_kaimal_power_in_a_band(void **state)
{
    (void)state;
    const double sigma = 1.5, L = 340.2, U = 12.0, a = L / U;
    const double f1 = 0.02, f2 = 0.1;
    /* 5 Hz sampling (above twice the highest sine, 2 Hz: no aliasing), 1,200 s: bins of
     * 1/1200 Hz. Band power = sum over the band's bins of 2 |X_k|^2 / N^2 (one-sided). */
    enum { FS = 5, T = 1200, N = FS * T };
    static double x[N];
    wind_def wd = {.speed_mps = U, .turb_sigma_mps = sigma, .turb_length_m = L};
    double est = 0;
    const int seeds = 8;
    for (int s = 0; s < seeds; s++) {
        wd.turb_seed = 1000u + (uint32_t)s;
        wind_turb wt;
        wind_turb_init(&wt, &wd);
        for (int i = 0; i < N; i++)
            x[i] = wind_turb_eval(&wt, (double)i / FS);
        int k1 = (int)ceil(f1 * T), k2 = (int)floor(f2 * T);
        double p = 0;
        for (int k = k1; k <= k2; k++) {
            double re = 0, im = 0, w = 2 * M_PI * k / N;
            for (int i = 0; i < N; i++) {
                re += x[i] * cos(w * i);
                im -= x[i] * sin(w * i);
            }
            p += 2 * (re * re + im * im) / ((double)N * N);
        }
        est += p / seeds;
    }
    double want = kaimal_band(sigma, a, f1, f2);
    /* The sines stand for cells of width ratio r = (f_hi/f_lo)^(1/N): a cell that straddles
     * a band edge counts wholly in or out, so the tolerance is one cell's variance at each
     * edge, from the closed form. */
    double r = pow(WIND_TURB_F_HI / WIND_TURB_F_LO, 1.0 / WIND_TURB_N);
    double tol = kaimal_band(sigma, a, f1 / sqrt(r), f1 * sqrt(r)) +
                 kaimal_band(sigma, a, f2 / sqrt(r), f2 * sqrt(r));
    printf("band [%g, %g] Hz: power %.4f (m/s)^2, Kaimal %.4f, tolerance %.4f\n", f1, f2, est, want,
           tol);
    assert_near(est, want, tol);
    /* The tolerance is a small part of the band's power, so the check means something. */
    assert_lt(tol, 0.25 * want);
}

static void turbulence_is_deterministic_and_seeded(void **state)
{
    (void)state;
    wind_def wd = {.speed_mps = 8, .turb_sigma_mps = 1.2, .turb_length_m = 340.2, .turb_seed = 7};
    wind_turb a, b;
    wind_turb_init(&a, &wd);
    wind_turb_init(&b, &wd);
    for (double t = 0; t < 100; t += 3.7)
        assert_dbl_eq(wind_turb_eval(&a, t), wind_turb_eval(&b, t));
    wd.turb_seed = 8;
    wind_turb_init(&b, &wd);
    assert_dbl_ne(wind_turb_eval(&a, 50.0), wind_turb_eval(&b, 50.0));
    assert_int_equal(wind_turb_matches(&a, &wd), 0);
    assert_int_equal(wind_turb_matches(&b, &wd), 1);

    /* Two worlds in turbulence with a discrete gust stay bit-identical. */
    char err[512];
    scenario sc;
    assert_int_equal(scenario_load_file(&sc, CRANE_SOURCE_DIR "/scenarios/s0-tower-lift.json", NULL, 0,
                                        NULL, err, sizeof err),
                     0);
    world *w1 = world_create(&sc), *w2 = world_create(&sc);
    assert_non_null(w1);
    assert_non_null(w2);
    wind_def wind = world_get_state(w1)->wind;
    wind.speed_mps = 10;
    wind.turb_sigma_mps = 2;
    wind.turb_seed = 42;
    wind.gust_start_s = 0.5;
    wind.gust_rise_s = 0.5;
    wind.gust_peak_mps = 8;
    wind.gust_duration_s = 2;
    world_set_wind(w1, &wind);
    world_set_wind(w2, &wind);
    world_inputs in;
    memset(&in, 0, sizeof in);
    for (int i = 0; i < 240; i++) {
        world_step(w1, &in, sc.dt);
        world_step(w2, &in, sc.dt);
    }
    assert_int_equal(world_hash(w1), world_hash(w2));
    /* The anemometer reads the whole wind at the world's time. */
    vec3 u = world_wind_now(w1);
    wind_turb wt;
    wind_turb_init(&wt, &wind);
    double t = world_get_state(w1)->t;
    double s = 10 + wind_sine_eval(&wind, t) + wind_turb_eval(&wt, t) + wind_gust_eval(&wind, t);
    assert_near(sqrt(u.x * u.x + u.y * u.y), fabs(s), 1e-9);
    world_destroy(w1);
    world_destroy(w2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(the_discrete_gust_follows_its_formula),
        cmocka_unit_test(turbulence_has_the_kaimal_variance_of_its_band),
        cmocka_unit_test(turbulence_has_the_kaimal_power_in_a_band),
        cmocka_unit_test(turbulence_is_deterministic_and_seeded),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
