/*
 * snd_openal.c: the sounds on an OpenAL device (OpenAL Soft), the only file that includes
 * OpenAL. One buffer per sound, synthesised at start (snd_synth.c), and one source each:
 * the warning beep, the cut-out alarm, the horn and the motor loop while they are wanted,
 * the motor retuned every frame (pitch and gain from its speed), the click played once.
 * Without a device, or muted, every call does nothing.
 */
#define _POSIX_C_SOURCE 200809L
#include "snd.h"

#include <AL/al.h>
#include <AL/alc.h>

#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

enum { S_WARN, S_CUT, S_HORN, S_MOTOR, S_CLICK, S__N };

struct snd_system {
    ALCdevice *dev;
    ALCcontext *ctx;
    ALuint buf[S__N], src[S__N];
    int playing[S__N];
};

static void upload(snd_system *s, int k, const int16_t *pcm, size_t n, int loop)
{
    alBufferData(s->buf[k], AL_FORMAT_MONO16, pcm, (ALsizei)(n * sizeof *pcm), SND_RATE);
    alSourcei(s->src[k], AL_BUFFER, (ALint)s->buf[k]);
    alSourcei(s->src[k], AL_LOOPING, loop ? AL_TRUE : AL_FALSE);
    alSourcei(s->src[k], AL_SOURCE_RELATIVE, AL_TRUE); /* in the listener's head */
}

snd_system *snd_create(int mute, int quiet)
{
    snd_system *s = calloc(1, sizeof *s);
    if (!s || mute)
        return s;
    /* Opening the device probes the system's audio back-ends, and on a machine without one
     * OpenAL Soft and ALSA write a dozen lines of their own to stderr. Their verdict is
     * our one line below, so stderr is parked on /dev/null for the probe (the other thread
     * writes nothing then: it is creating the window, whose errors come back in a buffer). */
    setenv("ALSOFT_LOGLEVEL", "0", 0);
    fflush(stderr);
    int saved = dup(2), null_fd = open("/dev/null", O_WRONLY);
    if (saved >= 0 && null_fd >= 0)
        dup2(null_fd, 2);
    s->dev = alcOpenDevice(NULL);
    if (saved >= 0 && null_fd >= 0)
        dup2(saved, 2);
    if (saved >= 0)
        close(saved);
    if (null_fd >= 0)
        close(null_fd);
    if (!s->dev) {
        if (!quiet)
            fprintf(stderr, "crane-client: no audio device: sound off\n");
        return s;
    }
    s->ctx = alcCreateContext(s->dev, NULL);
    if (!s->ctx || !alcMakeContextCurrent(s->ctx)) {
        if (!quiet)
            fprintf(stderr, "crane-client: the audio device refused a context: sound off\n");
        if (s->ctx)
            alcDestroyContext(s->ctx);
        alcCloseDevice(s->dev);
        s->dev = NULL;
        s->ctx = NULL;
        return s;
    }
    alGenBuffers(S__N, s->buf);
    alGenSources(S__N, s->src);
    /* one second each is enough for every loop; the click is 0.12 s */
    size_t n = SND_RATE;
    int16_t *pcm = malloc(n * sizeof *pcm);
    if (!pcm) {
        snd_destroy(s);
        return calloc(1, sizeof(snd_system));
    }
    upload(s, S_WARN, pcm, snd_synth_beep(pcm, n / 2, 1000.0, 0.5, 0.25), 1); /* 2 beeps/s */
    upload(s, S_CUT, pcm, snd_synth_alarm(pcm, n, 800.0, 1200.0, 0.25, 0.6), 1);
    upload(s, S_HORN, pcm, snd_synth_horn(pcm, n, 0.7), 1);
    upload(s, S_MOTOR, pcm, snd_synth_motor(pcm, n, 55.0, 0.6), 1);
    upload(s, S_CLICK, pcm, snd_synth_click(pcm, n * 12 / 100, 0.02, 0.6), 0);
    free(pcm);
    alSourcef(s->src[S_MOTOR], AL_GAIN, 0.0f);
    if (!quiet)
        fprintf(stderr, "crane-client: sound on (%s)\n",
                alcGetString(s->dev, ALC_DEVICE_SPECIFIER));
    return s;
}

void snd_destroy(snd_system *s)
{
    if (!s)
        return;
    if (s->ctx) {
        alSourceStopv(S__N, s->src);
        alDeleteSources(S__N, s->src);
        alDeleteBuffers(S__N, s->buf);
        alcMakeContextCurrent(NULL);
        alcDestroyContext(s->ctx);
    }
    if (s->dev)
        alcCloseDevice(s->dev);
    free(s);
}

int snd_active(const snd_system *s)
{
    return s && s->ctx;
}

static void want(snd_system *s, int k, int on)
{
    if (on && !s->playing[k])
        alSourcePlay(s->src[k]);
    else if (!on && s->playing[k])
        alSourceStop(s->src[k]);
    s->playing[k] = on;
}

void snd_update(snd_system *s, const snd_state *st)
{
    if (!snd_active(s))
        return;
    want(s, S_CUT, st->lmi_cutout);
    want(s, S_WARN, st->lmi_warning && !st->lmi_cutout);
    want(s, S_HORN, st->horn);
    double g = snd_motor_gain(st->motor);
    want(s, S_MOTOR, g > 0);
    alSourcef(s->src[S_MOTOR], AL_PITCH, (ALfloat)snd_motor_pitch(st->motor));
    alSourcef(s->src[S_MOTOR], AL_GAIN, (ALfloat)g);
}

void snd_radio_click(snd_system *s)
{
    if (!snd_active(s))
        return;
    alSourceStop(s->src[S_CLICK]);
    alSourcePlay(s->src[S_CLICK]);
}
