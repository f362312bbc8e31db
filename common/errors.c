/* errors.c: the text of the SIM_E* codes and the names of the simulation's events. */
#include "sim.h"

const char *sim_strerror(int err)
{
    switch (err) {
#define SIM_ERR_CASE(name, val, text)                                                              \
    case val:                                                                                      \
        return text;
        SIM_ERRORS(SIM_ERR_CASE)
#undef SIM_ERR_CASE
    }
    return "unknown error";
}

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
