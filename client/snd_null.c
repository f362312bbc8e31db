/*
 * snd_null.c: the sound interface when crane-client is built without OpenAL (libopenal-dev
 * missing): silent, and it says so once.
 */
#include "snd.h"

#include <stdio.h>
#include <stdlib.h>

struct snd_system {
    int unused;
};

snd_system *snd_create(int mute, int quiet)
{
    if (!mute && !quiet)
        fprintf(stderr, "crane-client: built without OpenAL: sound off\n");
    return calloc(1, sizeof(snd_system));
}

void snd_destroy(snd_system *s)
{
    free(s);
}

int snd_active(const snd_system *s)
{
    (void)s;
    return 0;
}

void snd_update(snd_system *s, const snd_state *st)
{
    (void)s;
    (void)st;
}

void snd_radio_click(snd_system *s)
{
    (void)s;
}
