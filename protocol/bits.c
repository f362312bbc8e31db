/*
 * bits.c: the bit writer and reader every message is built on, with ioquake3's sticky
 * error: once a write or read overflows, every later call is a no-op and the error stays,
 * so an encoder or decoder checks once at the end and a truncated packet can never make
 * it read outside its buffer. A value that does not fit the width it is written with is
 * an error of the same kind (PROTO_ERANGE), never cut to its low bits. Also the variable-length
 * integers (LEB128, zigzag), strings and the fixed-width little-endian fields of protocol_local.h.
 *
 * Bit order: bits fill each byte from its least significant bit; a value of n bits is
 * written least significant bit first. A byte-aligned 8/16/32-bit field is therefore a
 * plain little-endian integer, and a varint at a byte boundary is plain LEB128:
 *
 *     byte k:  bit 7 ............ bit 0
 *              (later bits)  (earlier bits)
 */
#include "protocol_local.h"

#include <string.h>

void proto_writer_init(proto_writer *w, uint8_t *buf, size_t cap)
{
    w->buf = buf;
    w->cap = buf ? cap : 0;
    w->bit = 0;
    w->error = 0;
}

void proto_reader_init(proto_reader *r, const uint8_t *buf, size_t len)
{
    r->buf = buf;
    r->len = buf ? len : 0;
    r->bit = 0;
    r->error = 0;
}

void proto__reader_fail(proto_reader *r, int err)
{
    if (!r->error)
        r->error = err;
}

void proto_write_bits(proto_writer *w, uint32_t value, int nbits)
{
    if (w->error)
        return;
    if (nbits < 1 || nbits > 32) {
        w->error = PROTO_EINVAL;
        return;
    }
    /* A value wider than its field would lose its high bits, and the decoder would read
     * another value without any error: refuse it. This is how a limit raised without its
     * field (64 bodies in a 4-bit count) shows: as an encoder error, not a wrong state. */
    if (nbits < 32 && (value >> nbits) != 0u) {
        w->error = PROTO_ERANGE;
        return;
    }
    /* Check the whole field first so an overflow never leaves half a field behind. */
    if (w->bit + (size_t)nbits > w->cap * 8u) {
        w->error = PROTO_ENOSPACE;
        return;
    }
    uint64_t v = value;
    /* The field and the bits already in its first byte in one 64-bit word (off + nbits <=
     * 39), stored a byte at a time. Bits above the field in its last byte are zero: every
     * byte is written from its least significant bit up, and a fresh byte starts from 0. */
    size_t byte = w->bit >> 3;
    unsigned off = (unsigned)(w->bit & 7u);
    uint64_t acc = (off ? (uint64_t)(w->buf[byte] & ((1u << off) - 1u)) : 0u) | (v << off);
    unsigned n = (off + (unsigned)nbits + 7u) >> 3;
    for (unsigned i = 0; i < n; i++)
        w->buf[byte + i] = (uint8_t)(acc >> (8u * i));
    w->bit += (size_t)nbits;
}

uint32_t proto_read_bits(proto_reader *r, int nbits)
{
    if (r->error)
        return 0;
    if (nbits < 1 || nbits > 32) {
        r->error = PROTO_EINVAL;
        return 0;
    }
    if (r->bit + (size_t)nbits > r->len * 8u) {
        r->error = PROTO_ETRUNC;
        return 0;
    }
    /* The bytes the field touches (at most 5, all inside the buffer by the check above)
     * into one 64-bit word, then the field out of it. */
    size_t byte = r->bit >> 3;
    unsigned off = (unsigned)(r->bit & 7u);
    unsigned n = (off + (unsigned)nbits + 7u) >> 3;
    uint64_t acc = 0;
    for (unsigned i = 0; i < n; i++)
        acc |= (uint64_t)r->buf[byte + i] << (8u * i);
    r->bit += (size_t)nbits;
    uint64_t v = acc >> off;
    return nbits == 32 ? (uint32_t)v : (uint32_t)(v & ((1u << nbits) - 1u));
}

void proto_write_varint(proto_writer *w, uint64_t v)
{
    do {
        uint32_t b = (uint32_t)(v & 0x7fu);
        v >>= 7;
        if (v)
            b |= 0x80u;
        proto_write_bits(w, b, 8);
    } while (v && !w->error);
}

uint64_t proto_read_varint(proto_reader *r)
{
    uint64_t v = 0;
    for (int i = 0; i < 10; i++) {
        uint32_t b = proto_read_bits(r, 8);
        if (r->error)
            return 0;
        /* The tenth byte carries bit 63 only. */
        if (i == 9 && b > 1u) {
            proto__reader_fail(r, PROTO_ERANGE);
            return 0;
        }
        v |= (uint64_t)(b & 0x7fu) << (7 * i);
        if (!(b & 0x80u))
            return v;
    }
    proto__reader_fail(r, PROTO_ERANGE);
    return 0;
}

void proto_write_svarint(proto_writer *w, int64_t v)
{
    uint64_t u = v < 0 ? ~((uint64_t)v << 1) : (uint64_t)v << 1;
    proto_write_varint(w, u);
}

int64_t proto_read_svarint(proto_reader *r)
{
    uint64_t u = proto_read_varint(r);
    int64_t half = (int64_t)(u >> 1);
    return (u & 1u) ? -half - 1 : half;
}

uint32_t proto__read_varint_max(proto_reader *r, uint32_t max)
{
    uint64_t v = proto_read_varint(r);
    if (v > max) {
        proto__reader_fail(r, PROTO_ERANGE);
        return 0;
    }
    return (uint32_t)v;
}

/* Largest n' <= n that does not cut a UTF-8 sequence of s (s has at least n + 1 bytes
 * readable when n < its length, which the callers guarantee). */
static size_t utf8_cut(const char *s, size_t n)
{
    while (n > 0 && ((unsigned char)s[n] & 0xc0u) == 0x80u)
        n--;
    return n;
}

void proto_write_string(proto_writer *w, const char *s, size_t max)
{
    if (!s)
        s = "";
    size_t n = 0; /* strnlen is POSIX, not C11 */
    while (n < max && s[n] != '\0')
        n++;
    if (n == max && s[n] != '\0')
        n = utf8_cut(s, n);
    proto_write_varint(w, n);
    proto__write_bytes(w, s, n);
}

void proto_read_string(proto_reader *r, char *out, size_t outlen, size_t max)
{
    uint64_t n = proto_read_varint(r);
    if (!r->error && n > max)
        proto__reader_fail(r, PROTO_ERANGE);
    const uint8_t *p = r->error ? NULL : proto__read_span(r, (size_t)n);
    if (outlen == 0)
        return;
    out[0] = '\0';
    if (!p)
        return;
    /* Decoded strings are C strings: an embedded NUL could not survive, refuse it. */
    if (memchr(p, 0, (size_t)n)) {
        proto__reader_fail(r, PROTO_ERANGE);
        return;
    }
    size_t k = (size_t)n;
    if (k > outlen - 1)
        k = utf8_cut((const char *)p, outlen - 1);
    memcpy(out, p, k);
    out[k] = '\0';
}

size_t proto_writer_bytes(const proto_writer *w)
{
    return (w->bit + 7u) / 8u;
}

int proto_reader_finish(proto_reader *r)
{
    if (r->error)
        return r->error;
    if ((r->bit + 7u) / 8u < r->len)
        return PROTO_ETRAILING;
    return 0;
}

void proto__write_u8(proto_writer *w, uint8_t v)
{
    proto_write_bits(w, v, 8);
}

void proto__write_u16(proto_writer *w, uint16_t v)
{
    proto_write_bits(w, v, 16);
}

void proto__write_u32(proto_writer *w, uint32_t v)
{
    proto_write_bits(w, v, 32);
}

void proto__write_f32(proto_writer *w, float v)
{
    uint32_t u;
    memcpy(&u, &v, sizeof u);
    proto_write_bits(w, u, 32);
}

void proto__write_f64(proto_writer *w, double v)
{
    uint64_t u;
    memcpy(&u, &v, sizeof u);
    proto_write_bits(w, (uint32_t)(u & 0xffffffffu), 32);
    proto_write_bits(w, (uint32_t)(u >> 32), 32);
}

uint8_t proto__read_u8(proto_reader *r)
{
    return (uint8_t)proto_read_bits(r, 8);
}

uint16_t proto__read_u16(proto_reader *r)
{
    return (uint16_t)proto_read_bits(r, 16);
}

uint32_t proto__read_u32(proto_reader *r)
{
    return proto_read_bits(r, 32);
}

float proto__read_f32(proto_reader *r)
{
    uint32_t u = proto_read_bits(r, 32);
    float v;
    memcpy(&v, &u, sizeof v);
    return v;
}

double proto__read_f64(proto_reader *r)
{
    uint64_t lo = proto_read_bits(r, 32);
    uint64_t hi = proto_read_bits(r, 32);
    uint64_t u = lo | (hi << 32);
    double v;
    memcpy(&v, &u, sizeof v);
    return v;
}

void proto__write_bytes(proto_writer *w, const void *p, size_t n)
{
    const uint8_t *b = p;
    if (w->error || n == 0)
        return;
    if ((w->bit & 7u) == 0) {
        size_t at = w->bit >> 3;
        if (n > w->cap - at) {
            w->error = PROTO_ENOSPACE;
            return;
        }
        memcpy(w->buf + at, b, n);
        w->bit += n * 8u;
        return;
    }
    for (size_t i = 0; i < n && !w->error; i++)
        proto_write_bits(w, b[i], 8);
}

const uint8_t *proto__read_span(proto_reader *r, size_t n)
{
    if (r->error)
        return NULL;
    if (r->bit & 7u) {
        proto__reader_fail(r, PROTO_ERANGE);
        return NULL;
    }
    size_t at = r->bit >> 3;
    if (n > r->len - at) {
        proto__reader_fail(r, PROTO_ETRUNC);
        return NULL;
    }
    r->bit += n * 8u;
    return r->buf + at;
}

void proto__write_header(proto_writer *w, proto_msg_type type)
{
    proto__write_u8(w, PROTO_MAGIC);
    proto__write_u8(w, (uint8_t)type);
}

int proto__read_header(proto_reader *r, const uint8_t *buf, size_t len, proto_msg_type type)
{
    if (!buf && len)
        return PROTO_EINVAL;
    int t = proto_peek_type(buf, len);
    if (t < 0)
        return t;
    if (t != (int)type)
        return PROTO_ETYPE;
    proto_reader_init(r, buf, len);
    r->bit = 16;
    return 0;
}

int proto__writer_result(const proto_writer *w)
{
    if (w->error)
        return w->error;
    return (int)proto_writer_bytes(w);
}
