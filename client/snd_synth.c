/*
 * snd_synth.c: the client's sounds, synthesised: beeps, the two-tone alarm, the horn, the
 * motor's hum and the radio click, as 16-bit mono PCM at SND_RATE. Pure functions of their
 * arguments (the click's noise has a fixed seed), so the unit tests can measure them.
 */
#include "snd.h"

#include <math.h>

#define TWO_PI 6.283185307179586

static int16_t clip(double v)
{
    v = v > 1 ? 1 : v < -1 ? -1 : v;
    return (int16_t)lrint(v * 32767.0);
}

size_t snd_synth_beep(int16_t *pcm, size_t n, double freq_hz, double amp, double on_s)
{
    size_t on = (size_t)(on_s * SND_RATE), ramp = (size_t)(0.005 * SND_RATE);
    for (size_t i = 0; i < n; i++) {
        double env = 0;
        if (i < on) {
            env = 1;
            if (i < ramp)
                env = (double)i / ramp;
            if (on - i < ramp)
                env = (double)(on - i) / ramp;
        }
        pcm[i] = clip(amp * env * sin(TWO_PI * freq_hz * (double)i / SND_RATE));
    }
    return n;
}

size_t snd_synth_alarm(int16_t *pcm, size_t n, double f1, double f2, double half_s, double amp)
{
    size_t half = (size_t)(half_s * SND_RATE);
    double phase = 0;
    for (size_t i = 0; i < n; i++) {
        double f = half > 0 && (i / half) % 2 == 1 ? f2 : f1;
        phase += TWO_PI * f / SND_RATE; /* continuous phase: no click at the switch */
        double v = sin(phase) + sin(3 * phase) / 3.0;
        pcm[i] = clip(amp * 0.75 * v);
    }
    return n;
}

size_t snd_synth_horn(int16_t *pcm, size_t n, double amp)
{
    static const double f[2] = {311.1, 370.0}; /* E flat 4 and F sharp 4 */
    for (size_t i = 0; i < n; i++) {
        double t = (double)i / SND_RATE, v = 0;
        for (int k = 0; k < 2; k++)
            for (int h = 1; h <= 7; h += 2)
                v += sin(TWO_PI * f[k] * h * t) / h;
        pcm[i] = clip(amp * 0.4 * v);
    }
    return n;
}

size_t snd_synth_motor(int16_t *pcm, size_t n, double base_hz, double amp)
{
    /* whole periods only: base_hz is taken as the nearest rate that fits exactly */
    size_t period = (size_t)lround(SND_RATE / base_hz);
    if (period == 0)
        period = 1;
    size_t used = n / period * period;
    for (size_t i = 0; i < used; i++) {
        double ph = TWO_PI * (double)(i % period) / (double)period, v = 0;
        for (int h = 1; h <= 8; h++)
            v += sin(h * ph) / h;
        pcm[i] = clip(amp * 0.55 * v);
    }
    return used;
}

size_t snd_synth_click(int16_t *pcm, size_t n, double tau_s, double amp)
{
    uint32_t x = 0x2545F491u;
    for (size_t i = 0; i < n; i++) {
        x ^= x << 13; /* xorshift32 */
        x ^= x >> 17;
        x ^= x << 5;
        double noise = (double)x / 2147483648.0 - 1.0;
        pcm[i] = clip(amp * noise * exp(-(double)i / (tau_s * SND_RATE)));
    }
    return n;
}

static double clamp01(double f)
{
    return f > 1 ? 1 : f > 0 ? f : 0; /* NaN -> 0 */
}

double snd_motor_pitch(double f)
{
    return 0.6 + clamp01(f);
}

double snd_motor_gain(double f)
{
    return 0.5 * sqrt(clamp01(f));
}
