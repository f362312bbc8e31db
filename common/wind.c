/*
 * wind.c: the wind a crane works in, as deterministic functions of the simulation time:
 * the mean an instructor sets, a sinusoidal gust, turbulence from the Kaimal spectrum and
 * one discrete gust. No state and no clock: the same wind_def and time give the same
 * wind on every machine, so worlds stay bit-identical and replays re-simulate it exactly.
 *
 * Turbulence is the spectral representation of Shinozuka and Deodatis (1991): a sum of
 * sines whose amplitudes carry the target spectrum's variance. The Kaimal spectrum of the
 * longitudinal component (IEC 61400-1 ed. 3, annex B) is
 *     S(f) = sigma^2 (4 L / U) / (1 + 6 f L / U)^(5/3),
 * whose integral from f1 to f2 has the closed form
 *     sigma^2 [(1 + 6 f1 L / U)^(-2/3) - (1 + 6 f2 L / U)^(-2/3)],
 * so each sine gets the exact variance of its cell rather than S at one frequency times the
 * cell's width (which on a log grid would be off by the spectrum's curvature).
 */
#include "sim_local.h"

#include <math.h>
#include <string.h>

/* splitmix64 (Steele, Lea and Flood 2014): a seed and an index give a well-mixed 64-bit
 * value without any state, so the k-th phase never depends on the order of evaluation. */
static uint64_t mix64(uint64_t x)
{
    x += 0x9e3779b97f4a7c15ull;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
    return x ^ (x >> 31);
}

/* The Kaimal variance below frequency f as the closed-form integral's term. */
static double kaimal_tail(double f, double a)
{
    return pow(1.0 + 6.0 * f * a, -2.0 / 3.0);
}

void wind_turb_init(wind_turb *wt, const wind_def *wd)
{
    memset(wt, 0, sizeof *wt);
    wt->sigma = wd->turb_sigma_mps;
    wt->length = wd->turb_length_m;
    wt->mean = wd->speed_mps;
    wt->seed = wd->turb_seed;
    if (!(wd->turb_sigma_mps > 0) || !isfinite(wd->turb_sigma_mps))
        return;
    double L = wd->turb_length_m > 0 ? wd->turb_length_m : WIND_TURB_L_DEFAULT;
    double U = fmax(wd->speed_mps, WIND_TURB_U_MIN);
    double a = L / U; /* s */
    double ratio = pow(WIND_TURB_F_HI / WIND_TURB_F_LO, 1.0 / WIND_TURB_N);
    double lo = WIND_TURB_F_LO;
    for (int k = 0; k < WIND_TURB_N; k++) {
        double hi = lo * ratio;
        double var = wd->turb_sigma_mps * wd->turb_sigma_mps * (kaimal_tail(lo, a) - kaimal_tail(hi, a));
        wt->f[k] = sqrt(lo * hi);
        /* A sine of amplitude A has variance A^2 / 2. */
        wt->amp[k] = sqrt(2.0 * fmax(var, 0.0));
        uint64_t r = mix64(((uint64_t)wd->turb_seed << 32) ^ (uint64_t)k);
        wt->phase[k] = 2.0 * M_PI * (double)(r >> 11) * 0x1.0p-53;
        lo = hi;
    }
}

int wind_turb_matches(const wind_turb *wt, const wind_def *wd)
{
    return wt->sigma == wd->turb_sigma_mps && wt->length == wd->turb_length_m &&
           wt->mean == wd->speed_mps && wt->seed == wd->turb_seed;
}

double wind_turb_eval(const wind_turb *wt, double t)
{
    if (!(wt->sigma > 0))
        return 0;
    double u = 0;
    for (int k = 0; k < WIND_TURB_N; k++)
        u += wt->amp[k] * cos(2.0 * M_PI * wt->f[k] * t + wt->phase[k]);
    return u;
}

double wind_gust_eval(const wind_def *wd, double t)
{
    double P = wd->gust_peak_mps, D = wd->gust_duration_s;
    if (P == 0 || !(D > 0))
        return 0;
    double tau = t - wd->gust_start_s;
    if (tau <= 0 || tau >= D)
        return 0;
    /* A rise longer than half the gust would overlap the fall: it is the half then. */
    double r = fmin(fmax(wd->gust_rise_s, 0.0), 0.5 * D);
    if (r <= 0)
        return P;
    if (tau < r)
        return 0.5 * P * (1.0 - cos(M_PI * tau / r));
    if (tau > D - r)
        return 0.5 * P * (1.0 - cos(M_PI * (D - tau) / r));
    return P;
}

double wind_sine_eval(const wind_def *wd, double t)
{
    if (wd->gust_amp_mps == 0 || !(wd->gust_period_s > 0))
        return 0;
    /* Two incommensurate sines: a gust pattern that does not repeat every period. */
    double ph = 2.0 * M_PI * t / wd->gust_period_s;
    return wd->gust_amp_mps * (0.7 * sin(ph) + 0.3 * sin(2.618 * ph + 1.0));
}

vec3 wind_at(const wind_def *wd, const wind_turb *wt, double t)
{
    double s = wd->speed_mps + wind_sine_eval(wd, t) + wind_gust_eval(wd, t);
    if (wt)
        s += wind_turb_eval(wt, t);
    return v3(s * cos(wd->direction_rad), s * sin(wd->direction_rad), 0);
}
