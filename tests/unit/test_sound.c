/*
 * test_sound.c: the windowed client's synthesised sounds (client/snd_synth.c), measured
 * from their samples against what each is asked for:
 *  - a beep's frequency from its zero crossings (+-1 %), its peak (+-1 %), silence after it;
 *  - the cut-out alarm's two tones, one in each half period (+-2 %);
 *  - the motor loop holds whole periods: it joins itself without a step larger than the
 *    steepest step inside it;
 *  - the click decays: the RMS of its last tenth is under 5 % of its first tenth's;
 *  - the motor's pitch is 0.6 at rest and 1.6 at full speed, linear between, its gain 0 at
 *    rest and 0.5 at full speed, monotonic; NaN and out-of-range speeds are clamped.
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

#include "snd.h"

/* Frequency from the rising zero crossings between samples i0 and i1. */
static double freq_of(const int16_t *p, size_t i0, size_t i1)
{
    size_t first = 0, last = 0;
    int n = 0;
    for (size_t i = i0 + 1; i < i1; i++)
        if (p[i - 1] < 0 && p[i] >= 0) {
            if (n == 0)
                first = i;
            last = i;
            n++;
        }
    return n > 1 ? (double)(n - 1) * SND_RATE / (double)(last - first) : 0;
}

static double rms(const int16_t *p, size_t i0, size_t i1)
{
    double s = 0;
    for (size_t i = i0; i < i1; i++)
        s += (double)p[i] * p[i];
    return sqrt(s / (double)(i1 - i0));
}

static void test_a_beep_has_its_frequency_and_level_then_silence(void **state)
{
    (void)state;
    size_t n = SND_RATE / 2;
    int16_t *p = calloc(n, sizeof *p);
    assert_non_null(p);
    snd_synth_beep(p, n, 1000.0, 0.5, 0.25);
    double f = freq_of(p, 0, n / 2);
    int peak = 0;
    for (size_t i = 0; i < n / 2; i++)
        peak = abs(p[i]) > peak ? abs(p[i]) : peak;
    printf("beep: %.2f Hz, peak %d (want 1000 Hz, %d)\n", f, peak, (int)(0.5 * 32767));
    assert_near(f, 1000.0, 10.0);
    assert_near(peak, 0.5 * 32767, 0.01 * 0.5 * 32767);
    assert_int_equal(abs(p[0]) < 400, 1); /* ramped in: no click */
    for (size_t i = n / 2 + 1; i < n; i++)
        assert_int_equal(p[i], 0);
    free(p);
}

static void test_the_cut_out_alarm_alternates_two_tones(void **state)
{
    (void)state;
    size_t n = SND_RATE;
    int16_t *p = calloc(n, sizeof *p);
    assert_non_null(p);
    snd_synth_alarm(p, n, 800.0, 1200.0, 0.25, 0.6);
    size_t q = SND_RATE / 4;
    double f1 = freq_of(p, 0, q), f2 = freq_of(p, q, 2 * q), f3 = freq_of(p, 2 * q, 3 * q);
    printf("alarm: %.1f Hz, %.1f Hz, %.1f Hz\n", f1, f2, f3);
    assert_near(f1, 800.0, 16.0);
    assert_near(f2, 1200.0, 24.0);
    assert_near(f3, 800.0, 16.0);
    free(p);
}

static void test_the_motor_loop_joins_itself_without_a_seam(void **state)
{
    (void)state;
    size_t n = SND_RATE;
    int16_t *p = calloc(n, sizeof *p);
    assert_non_null(p);
    size_t used = snd_synth_motor(p, n, 55.0, 0.6);
    int steepest = 0;
    for (size_t i = 1; i < used; i++)
        steepest = abs(p[i] - p[i - 1]) > steepest ? abs(p[i] - p[i - 1]) : steepest;
    int seam = abs(p[0] - p[used - 1]);
    printf("motor: %zu of %zu samples (%.2f Hz), seam step %d, steepest step inside %d\n", used, n,
           freq_of(p, 0, used), seam, steepest);
    assert_int_le(seam, steepest);
    assert_int_le(n - used, SND_RATE / 55 + 1);
    assert_near(freq_of(p, 0, used), 55.0, 0.6);
    free(p);
}

static void test_the_radio_click_decays(void **state)
{
    (void)state;
    size_t n = SND_RATE * 12 / 100;
    int16_t *p = calloc(n, sizeof *p);
    assert_non_null(p);
    snd_synth_click(p, n, 0.02, 0.6);
    double a = rms(p, 0, n / 10), b = rms(p, n - n / 10, n);
    printf("click: RMS first tenth %.0f, last tenth %.0f\n", a, b);
    assert_gt(a, 1000.0);
    assert_lt(b, 0.05 * a);
    free(p);
}

static void test_motor_pitch_and_gain_follow_the_axis_speed(void **state)
{
    (void)state;
    assert_near(snd_motor_pitch(0), 0.6, 1e-12);
    assert_near(snd_motor_pitch(1), 1.6, 1e-12);
    assert_near(snd_motor_pitch(0.25), 0.85, 1e-12);
    assert_near(snd_motor_pitch(3), 1.6, 1e-12);
    assert_near(snd_motor_pitch(-1), 0.6, 1e-12);
    assert_near(snd_motor_pitch(NAN), 0.6, 1e-12);
    assert_near(snd_motor_gain(0), 0.0, 1e-12);
    assert_near(snd_motor_gain(1), 0.5, 1e-12);
    assert_near(snd_motor_gain(0.25), 0.25, 1e-12);
    assert_near(snd_motor_gain(NAN), 0.0, 1e-12);
    double prev_p = 0, prev_g = -1;
    for (int i = 0; i <= 100; i++) {
        double f = i / 100.0;
        assert_gt(snd_motor_pitch(f), prev_p);
        assert_ge(snd_motor_gain(f), prev_g);
        prev_p = snd_motor_pitch(f);
        prev_g = snd_motor_gain(f);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_a_beep_has_its_frequency_and_level_then_silence),
        cmocka_unit_test(test_the_cut_out_alarm_alternates_two_tones),
        cmocka_unit_test(test_the_motor_loop_joins_itself_without_a_seam),
        cmocka_unit_test(test_the_radio_click_decays),
        cmocka_unit_test(test_motor_pitch_and_gain_follow_the_axis_speed),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
