/*
 * signals.c: the standard hand signals (OSHA 29 CFR 1926 Subpart CC, Appendix A) by number
 * and name, as input scripts, events, the wire and the clients' signal keys spell them.
 * The table itself is SIM_SIGNALS in sim.h, so the numbers are stable and only appended to.
 */
#include "sim.h"

#include <string.h>

static const char *const signal_names[SIG__COUNT] = {
#define SIM_SIG_NAME(name, text) [name] = text,
    SIM_SIGNALS(SIM_SIG_NAME)
#undef SIM_SIG_NAME
};

const char *sim_signal_name(int i)
{
    if (i < 0 || i >= SIG__COUNT)
        return NULL;
    return signal_names[i];
}

int sim_signal_find(const char *name)
{
    if (!name)
        return -1;
    for (int i = 0; i < SIG__COUNT; i++)
        if (strcmp(signal_names[i], name) == 0)
            return i;
    return -1;
}

int sim_signal_is_motion(int i)
{
    switch (i) {
    case SIG_HOIST:
    case SIG_LOWER:
    case SIG_SWING_LEFT:
    case SIG_SWING_RIGHT:
    case SIG_RAISE_BOOM:
    case SIG_LOWER_BOOM:
    case SIG_RAISE_BOOM_LOWER_LOAD:
    case SIG_LOWER_BOOM_RAISE_LOAD:
    case SIG_EXTEND_BOOM:
    case SIG_RETRACT_BOOM:
    case SIG_TROLLEY_IN:
    case SIG_TROLLEY_OUT:
    case SIG_TRAVEL:
        return 1;
    default:
        return 0;
    }
}
