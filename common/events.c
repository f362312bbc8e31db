/*
 * events.c: the events one world_step() reports (collisions, completion, the load moment
 * limiter, joint limits) and their names. The list lives in the world and is cleared at the
 * start of every step; the files that detect events append to it, so none of them needs
 * another's functions to report one.
 */
#include "sim_local.h"

const char *sim_event_name(event_type t)
{
    static const char *const names[EV__COUNT] = {
        [EV_COLLISION] = "collision",
        [EV_COLLISION_END] = "collision_end",
        [EV_COMPLETE] = "complete",
        [EV_OVERLOAD_WARNING] = "overload_warning",
        [EV_OVERLOAD_CUTOUT] = "overload_cutout",
        [EV_OVERLOAD_CLEAR] = "overload_clear",
        [EV_LIMIT_REACHED] = "limit_reached",
    };
    if ((unsigned)t < EV__COUNT && names[t])
        return names[t];
    return "unknown";
}

void sim_event_clear(sim_event_list *l)
{
    l->n = 0;
    l->dropped = 0;
}

void sim_event_emit(sim_event_list *l, uint64_t tick, event_type t, const char *a, const char *b,
                    vec3 p, double value)
{
    if (l->n >= SIM_MAX_EVENTS) {
        l->dropped++;
        return;
    }
    sim_event *e = &l->ev[l->n++];
    memset(e, 0, sizeof *e);
    e->type = t;
    e->tick = tick;
    sim_strlcpy(e->a, a ? a : "", sizeof e->a);
    sim_strlcpy(e->b, b ? b : "", sizeof e->b);
    e->point = p;
    e->value = value;
}
