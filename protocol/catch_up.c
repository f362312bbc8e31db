/*
 * catch_up.c: MSG_CATCH_UP, what a client that joins a session late has missed: the hand
 * signal in force (and whether the crane answered it) and the task's state (which targets
 * are done). Without it a late joiner's signal banner and task display stay empty until the
 * next signal or landing. docs/protocol.md 4.18 has the bytes and an example.
 *
 *  CATCH_UP 18: var tick | u8 flags (PROTO_CU_*) | u8 signal | var signal_tick |
 *               str(32) signaller | u8 n_targets | u8 done (bit i: target i)
 */
#include "protocol_local.h"

#include <string.h>

_Static_assert(SIM_MAX_TARGETS <= 8, "msg_catch_up.done has a bit per target in one byte");

static int catch_up_ok(const msg_catch_up *m)
{
    if ((m->flags & ~PROTO_CU_KNOWN) != 0 || m->signal >= SIG__COUNT ||
        m->n_targets > SIM_MAX_TARGETS || strlen(m->signaller) > PROTO_NAME_LEN)
        return 0;
    if ((unsigned)m->done >> m->n_targets != 0)
        return 0;
    /* Without a signal in force its fields are empty, so one state has one encoding. */
    if (!(m->flags & PROTO_CU_SIGNAL) &&
        ((m->flags & (PROTO_CU_ANSWERED | PROTO_CU_SLOWLY)) || m->signal != 0 ||
         m->signal_tick != 0 || m->signaller[0] != '\0'))
        return 0;
    return 1;
}

int proto_encode_catch_up(uint8_t *buf, size_t cap, const msg_catch_up *m)
{
    if (!buf || !m)
        return PROTO_EINVAL;
    if (!catch_up_ok(m))
        return PROTO_EINVAL;
    proto_writer w;
    proto_writer_init(&w, buf, cap);
    proto__write_header(&w, MSG_CATCH_UP);
    proto_write_varint(&w, m->tick);
    proto__write_u8(&w, m->flags);
    proto__write_u8(&w, m->signal);
    proto_write_varint(&w, m->signal_tick);
    proto_write_string(&w, m->signaller, PROTO_NAME_LEN);
    proto__write_u8(&w, m->n_targets);
    proto__write_u8(&w, m->done);
    return proto__writer_result(&w);
}

int proto_decode_catch_up(const uint8_t *buf, size_t len, msg_catch_up *m)
{
    if (!m)
        return PROTO_EINVAL;
    memset(m, 0, sizeof *m);
    proto_reader r;
    int rc = proto__read_header(&r, buf, len, MSG_CATCH_UP);
    if (rc)
        return rc;
    m->tick = proto__read_varint_max(&r, UINT32_MAX);
    m->flags = proto__read_u8(&r);
    m->signal = proto__read_u8(&r);
    m->signal_tick = proto__read_varint_max(&r, UINT32_MAX);
    proto_read_string(&r, m->signaller, sizeof m->signaller, PROTO_NAME_LEN);
    m->n_targets = proto__read_u8(&r);
    m->done = proto__read_u8(&r);
    if (!r.error && !catch_up_ok(m))
        proto__reader_fail(&r, PROTO_ERANGE);
    return proto_reader_finish(&r);
}
