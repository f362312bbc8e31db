/*
 * protocol_local.h: internals shared by the files of protocol/ and by nothing else.
 * Fixed-width little-endian fields written through the bit writer, raw byte runs, and the
 * two-byte header (PROTO_MAGIC, type) that starts every message.
 */
#ifndef CRANE_PROTOCOL_LOCAL_H
#define CRANE_PROTOCOL_LOCAL_H

#include "protocol.h"

/* Counts and indices that messages.c writes as one byte (proto__write_u8): each limit must
 * fit, so raising one past 255 fails the build rather than wrapping on the wire. */
_Static_assert(SIM_MAX_AXES <= UINT8_MAX, "msg_input.n_axes is one byte");
_Static_assert(PROTO_INPUT_REDUNDANCY <= UINT8_MAX, "msg_input.n_frames is one byte");
_Static_assert(SIM_MAX_CRANES < UINT8_MAX, "a crane index is one byte, 255 (-1) for none");
_Static_assert(PROTO_MAX_SESSIONS_LISTED <= UINT8_MAX, "msg_session_list.n is one byte");
_Static_assert(PROTO_MAX_ROSTER <= UINT8_MAX, "msg_roster.n is one byte");
_Static_assert(PROTO_MAX_RECORDINGS_LISTED <= UINT8_MAX, "msg_recording_list.n is one byte");
_Static_assert(SIG__COUNT <= UINT8_MAX, "a hand signal is one byte");

/* Fixed-width fields. Written at a byte boundary they are plain little-endian bytes. */
void proto__write_u8(proto_writer *w, uint8_t v);
void proto__write_u16(proto_writer *w, uint16_t v);
void proto__write_u32(proto_writer *w, uint32_t v);
void proto__write_f32(proto_writer *w, float v);
void proto__write_f64(proto_writer *w, double v);
uint8_t proto__read_u8(proto_reader *r);
uint16_t proto__read_u16(proto_reader *r);
uint32_t proto__read_u32(proto_reader *r);
float proto__read_f32(proto_reader *r);
double proto__read_f64(proto_reader *r);

/* A varint that must fit in [0, max]; PROTO_ERANGE otherwise (sticky, returns 0). */
uint32_t proto__read_varint_max(proto_reader *r, uint32_t max);

/* Raw bytes. proto__read_span returns a pointer into the reader's buffer (NULL and
 * PROTO_ETRUNC when fewer than n bytes remain, PROTO_ERANGE when not byte-aligned). */
void proto__write_bytes(proto_writer *w, const void *p, size_t n);
const uint8_t *proto__read_span(proto_reader *r, size_t n);

/* Sets a reader's sticky error unless one is already set. */
void proto__reader_fail(proto_reader *r, int err);

/* Header: magic and type. The reader variant returns 0 or EMAGIC / ETYPE / ETRUNC. */
void proto__write_header(proto_writer *w, proto_msg_type type);
int proto__read_header(proto_reader *r, const uint8_t *buf, size_t len, proto_msg_type type);

/* Encoder epilogue: the writer's error, or the number of bytes written. */
int proto__writer_result(const proto_writer *w);

#endif
