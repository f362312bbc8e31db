/*
 * snd.h: the windowed client's sound (client_gfx): the LMI's warning and cut-out alarms,
 * the horn, the motors (their pitch follows the axis speed) and a radio click when a hand
 * signal arrives. Every sound is synthesised in code (snd_synth.c, pure and tested); the
 * device is OpenAL's, included only in snd_openal.c (snd_null.c when OpenAL was not found
 * at build time). A machine without an audio device runs silently after one log line.
 * Single-threaded: create it on any thread, then use it from one.
 */
#ifndef CRANE_CLIENT_SND_H
#define CRANE_CLIENT_SND_H

#include <stddef.h>
#include <stdint.h>

#define SND_RATE 22050 /* Hz, mono 16-bit: plenty for alarms and motors */

/* ---- synthesis (snd_synth.c): each fills n samples at SND_RATE and returns n ---------- */

/* A sine beep of freq_hz at amplitude amp (0..1 of full scale) for on_s, then silence for
 * the rest of the buffer; 5 ms ramps at both ends of the tone so it does not click. */
size_t snd_synth_beep(int16_t *pcm, size_t n, double freq_hz, double amp, double on_s);
/* The cut-out alarm: two tones alternating every half_s (f1, then f2), square-ish (a sine
 * with its third harmonic) so it cuts through motor noise. */
size_t snd_synth_alarm(int16_t *pcm, size_t n, double f1, double f2, double half_s, double amp);
/* A truck-like horn: two detuned tones (a minor third) with odd harmonics. */
size_t snd_synth_horn(int16_t *pcm, size_t n, double amp);
/* The motor's hum at its rest pitch: a sawtooth-like sum of harmonics of base_hz. The
 * buffer holds a whole number of periods (n is rounded down to one), so it loops without a
 * seam; returns the samples used. */
size_t snd_synth_motor(int16_t *pcm, size_t n, double base_hz, double amp);
/* A radio click: a burst of noise decaying with time constant tau_s (a fixed seed: the
 * same click every time). */
size_t snd_synth_click(int16_t *pcm, size_t n, double tau_s, double amp);

/* The motor's playback pitch and gain for a speed fraction f (|rate| / v_max of the
 * fastest axis, clamped to 0..1): pitch 0.6 at rest rising linearly to 1.6 at full speed;
 * gain 0 at rest rising as sqrt(f) to 0.5 (a motor that barely turns is still heard). */
double snd_motor_pitch(double f);
double snd_motor_gain(double f);

/* ---- the device (snd_openal.c) ---------------------------------------------------------- */

typedef struct snd_system snd_system;

/* What should sound now. */
typedef struct {
    int lmi_warning; /* the LMI's warning stands (the intermittent beep) */
    int lmi_cutout;  /* the cut-out stands (the two-tone alarm, instead of the beep) */
    int horn;        /* a crane's horn sounds (any crane: the whole crew hears it) */
    double motor;    /* speed fraction of the fastest moving axis, 0..1 (0: silent) */
} snd_state;

/* Opens the default audio device and builds the sounds. mute: no device at all. Never
 * NULL unless out of memory; without a device (or muted) it is a silent one, and it says
 * so in one line on stderr (unless quiet or muted). */
snd_system *snd_create(int mute, int quiet);
/* Closes the device; accepts NULL. */
void snd_destroy(snd_system *s);
/* 1 when sound is really playing (a device is open). */
int snd_active(const snd_system *s);
/* Starts, stops and retunes the looping sounds to match st. */
void snd_update(snd_system *s, const snd_state *st);
/* Plays the radio click once. */
void snd_radio_click(snd_system *s);

#endif
