/*
 * errors.c: the static texts of protocol/: PROTO_E* codes, role names, event names, and
 * proto_peek_type(), the first look a receiver takes at any datagram.
 */
#include "protocol_local.h"

const char *proto_strerror(int err)
{
    switch (err) {
#define PROTO_ERR_CASE(name, val, text)                                                            \
    case val:                                                                                      \
        return text;
        PROTO_ERRORS(PROTO_ERR_CASE)
#undef PROTO_ERR_CASE
    }
    return "unknown error";
}

const char *proto_role_name(proto_role r)
{
    switch (r) {
    case ROLE_NONE:
        return "none";
    case ROLE_OPERATOR:
        return "operator";
    case ROLE_SIGNAL:
        return "signal";
    case ROLE_INSTRUCTOR:
        return "instructor";
    case ROLE_OBSERVER:
        return "observer";
    }
    return "none";
}

const char *proto_event_name(int type)
{
    static const char *const server_names[] = {
        "signal", "role_joined", "role_left", "operator_lost", "paused",  "resumed",
        "reset",  "wind_set",    "fault",     "session_ended", "deadman",
        "recording_stopped", "replay_diverged", "branch_opened", "replay_end",
        "switched",
    };
    _Static_assert(sizeof server_names / sizeof server_names[0] == PEV_SWITCHED - PEV_SIGNAL + 1,
                   "one name per server event");
    _Static_assert((int)EV__COUNT <= (int)PEV_SIGNAL, "sim events fit below the server's");
    if (type >= 0 && type < EV__COUNT)
        return sim_event_name((event_type)type);
    if (type >= PEV_SIGNAL && type <= PEV_SWITCHED)
        return server_names[type - PEV_SIGNAL];
    if (type == PEV_DEDUCTION)
        return "deduction";
    if (type == PEV_SCORE)
        return "score";
    if (type == PEV_SEAT_TAKEN_OVER)
        return "seat_taken_over";
    if (type == PEV_HORN)
        return "horn";
    /* The instructor's events, numbered apart from the ones above. */
    if (type == PEV_SESSION_OPENED)
        return "session_opened";
    if (type == PEV_GUST)
        return "gust";
    return "unknown";
}

int proto_peek_type(const uint8_t *buf, size_t len)
{
    if (!buf || len == 0)
        return PROTO_ETRUNC;
    if (buf[0] != PROTO_MAGIC)
        return PROTO_EMAGIC;
    if (len < 2)
        return PROTO_ETRUNC;
    if (buf[1] < MSG_HELLO || buf[1] > MSG_REPLAY_DEDUCTIONS)
        return PROTO_ETYPE;
    return buf[1];
}
