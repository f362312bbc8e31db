/*
 * scenario_find.c: look-ups by id in a loaded scenario, for the loader (references between
 * sections), input scripts, the server and the clients. Pure functions of the struct; the
 * bottom of the loader's files, calling none of them.
 */
#include "sim.h"

#include <string.h>

int scenario_find_crane(const scenario *s, const char *id)
{
    for (int i = 0; s && id && i < s->n_cranes; i++)
        if (strcmp(s->cranes[i].id, id) == 0)
            return i;
    return -1;
}

int scenario_find_body(const scenario *s, const char *id)
{
    for (int i = 0; s && id && i < s->n_bodies; i++)
        if (strcmp(s->bodies[i].id, id) == 0)
            return i;
    return -1;
}

int scenario_find_rope(const scenario *s, const char *id)
{
    for (int i = 0; s && id && i < s->n_ropes; i++)
        if (strcmp(s->ropes[i].id, id) == 0)
            return i;
    return -1;
}

int scenario_find_axis(const crane_def *c, const char *id)
{
    for (int i = 0; c && id && i < c->n_axes; i++)
        if (strcmp(c->axes[i].id, id) == 0)
            return i;
    return -1;
}
