/*
 * record_local.h: internals shared by the files of record/. No other folder includes it.
 *
 * The numbers of the file format (docs/recording.md draws every byte), the byte helpers
 * both directions use (little-endian fixed fields, LEB128 varints, zigzag), the lever
 * quantisation rule, the CRC-32 and the zstd wrapper (rec_zstd.c is the one file that
 * includes zstd.h), and the reader's decoded arrays, which the player walks.
 */
#ifndef CRANE_RECORD_LOCAL_H
#define CRANE_RECORD_LOCAL_H

#include "record.h"

#include <stdint.h>
#include <string.h>

/* ------------------------------------------------------------------------------------------
 * Format numbers
 */
/* 89 43 52 45 43 0d 0a 1a: a text-mode copy, or a file that is not binary-clean, shows. */
#define REC_MAGIC "\211CREC\r\n\032"
#define REC_MAGIC_LEN 8
#define REC_HDR_FIXED 68 /* magic .. dt: the fixed-width part of the header */
#define REC_TRAILER_MAGIC "CRIX"
#define REC_TRAILER_LEN 12 /* u64 index offset + 4 bytes magic */

/* Chunk byte 0: 1010 G Z TT (sync nibble, gap present, zstd, type). */
#define REC_SYNC_MASK 0xf0u
#define REC_SYNC 0xa0u
#define REC_CHUNK_GAP 0x08u
#define REC_CHUNK_ZSTD 0x04u
#define REC_CHUNK_TYPE 0x03u
enum { REC_CHUNK_DATA = 1, REC_CHUNK_KEYFRAME = 2, REC_CHUNK_INDEX = 3 };

/* Limits a reader enforces on untrusted lengths. */
#define REC_CHUNK_MAX (16u << 20) /* stored and decompressed bytes of one chunk */
/* A data chunk smaller than this is stored raw: a flushed zstd block costs 3 bytes and
 * gains nothing on a few bytes. */
#define REC_STREAM_MIN 24
#define REC_STREAM_LEVEL 16         /* zstd level of the data stream (btultra within the limits) */
#define REC_HEADER_MAX (16u << 20)  /* header bytes, and the decompressed scenario JSON */
#define REC_STATE_MAX (1u << 20)    /* a keyframe's state_size, whatever the build */
#define REC_FILE_MAX (1024u << 20)  /* rec_reader_open() reads at most this */
#define REC_BUDGET_BASE (16u << 20) /* decoded bytes allowed: this + 256 per file byte */
#define REC_BUDGET_PER_BYTE 256u

/* Record tag byte: bits 0-2 the type, bits 3-7 per type. */
#define REC_TAG_TYPE 0x07u
enum { REC_R_INPUTS = 0, REC_R_OP = 1, REC_R_EVENT = 2, REC_R_HASH = 3, REC_R_AGAIN = 4 };
/* again: inputs of the crane, axes and form (0 or 3) of the chunk's previous inputs record,
 * at the same step gap, which is not written: only the levers' bytes follow. A gamepad's
 * every-tick record is then 1 + n_axes bytes. Bits 3-7 are 0. */
/* inputs: bits 3-4 crane, bit 5 switches follow, bits 6-7 the levers' form: every changed
 * lever in one byte, every one in the wide form, or a mask of the wide ones follows */
#define REC_IN_CRANE_SHIFT 3
#define REC_IN_SW 0x20u
#define REC_IN_FORM_SHIFT 6
enum { REC_FORM_NARROW = 0, REC_FORM_WIDE = 1, REC_FORM_MIXED = 2, REC_FORM_PREDICTED = 3 };
/* op: bits 3-5 rec_op_kind, or REC__OP_WIND_GUSTS: a wind with its gust profiles (what
 * writers write for REC_OP_WIND; readers give it back as REC_OP_WIND) */
#define REC_OP_SHIFT 3
#define REC__OP_WIND_GUSTS 5u
/* event: bit 3 point follows, bit 4 value follows, bit 5 tick back follows */
#define REC_EV_POINT 0x08u
#define REC_EV_VALUE 0x10u
#define REC_EV_BACK 0x20u

/* Event texts: a varint c, then for an even c a literal of c / 2 bytes, for an odd c the
 * text numbered (c - 1) / 2: the first REC_TEXTS distinct non-empty literals of the file are
 * numbered in order (a part name or a signal repeats all session long). */
#define REC_TEXTS 64
typedef struct {
    int n;
    uint8_t len[REC_TEXTS];
    char s[REC_TEXTS][REC_TEXT_LEN];
} rec_texts;

/* Levers: k / 32767 for an integer k in [-32767, 32767] is coded by k; -32768 in the wide
 * (int16) form escapes to the 8 raw bytes of any other double. */
#define REC_LEVER_SCALE 32767
#define REC_LEVER_ESCAPE (-32768)
#define REC_K_NONE INT32_MIN /* the lever is not a multiple of 1/32767 */

#define REC_KF_XOR 0x01u /* keyframe flags: the state is XORed with the previous keyframe's */

_Static_assert(SIM_MAX_CRANES <= 4, "the inputs tag has two bits for the crane");
_Static_assert(SIM_MAX_AXES <= 8, "an axis mask is one byte");
_Static_assert(REC_OP_RESET <= 7, "the op tag has three bits for the kind");
_Static_assert(REC_MAX_SEATS <= 255 && REC_BUILD_LEN <= 128 && REC_PARENT_LEN <= 16384,
               "header counts and string lengths fit their fields");

/* ------------------------------------------------------------------------------------------
 * Byte helpers. A writer checks space before it writes a record (rec__put_* never check);
 * a reader is a cursor with a sticky error, so a decoder checks once at the end of a
 * record and a truncated field can never make it read past its buffer.
 */
static inline uint8_t *rec__put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    return p + 2;
}
static inline uint8_t *rec__put_u32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
    return p + 4;
}
static inline uint8_t *rec__put_u64(uint8_t *p, uint64_t v)
{
    for (int i = 0; i < 8; i++)
        p[i] = (uint8_t)(v >> (8 * i));
    return p + 8;
}
static inline uint64_t rec__f64_bits(double d)
{
    uint64_t v;
    memcpy(&v, &d, sizeof v);
    return v;
}
static inline double rec__bits_f64(uint64_t v)
{
    double d;
    memcpy(&d, &v, sizeof d);
    return d;
}
static inline uint8_t *rec__put_f64(uint8_t *p, double d)
{
    return rec__put_u64(p, rec__f64_bits(d));
}
#define REC_VARINT_MAX 10
static inline uint8_t *rec__put_varint(uint8_t *p, uint64_t v)
{
    while (v >= 0x80u) {
        *p++ = (uint8_t)(v | 0x80u);
        v >>= 7;
    }
    *p++ = (uint8_t)v;
    return p;
}
static inline uint64_t rec__zigzag(int64_t v)
{
    return ((uint64_t)v << 1) ^ (v < 0 ? UINT64_MAX : 0u);
}
static inline int64_t rec__unzigzag(uint64_t v)
{
    return (int64_t)(v >> 1) ^ -(int64_t)(v & 1u);
}
static inline uint32_t rec__get_u32le(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static inline uint64_t rec__get_u64le(const uint8_t *p)
{
    return (uint64_t)rec__get_u32le(p) | (uint64_t)rec__get_u32le(p + 4) << 32;
}

typedef struct {
    const uint8_t *p, *end;
    int bad; /* sticky: a read ran past the end or a varint was malformed */
} rec_cursor;

static inline rec_cursor rec__cursor(const uint8_t *p, size_t n)
{
    rec_cursor c = {p, p + n, 0};
    return c;
}
static inline size_t rec__left(const rec_cursor *c)
{
    return c->bad ? 0 : (size_t)(c->end - c->p);
}
static inline const uint8_t *rec__take(rec_cursor *c, size_t n)
{
    if (c->bad || (size_t)(c->end - c->p) < n) {
        c->bad = 1;
        return NULL;
    }
    const uint8_t *q = c->p;
    c->p += n;
    return q;
}
static inline uint8_t rec__get_u8(rec_cursor *c)
{
    const uint8_t *q = rec__take(c, 1);
    return q ? q[0] : 0;
}
static inline uint16_t rec__get_u16(rec_cursor *c)
{
    const uint8_t *q = rec__take(c, 2);
    if (!q)
        return 0;
    uint16_t v = (uint16_t)((unsigned)q[1] << 8);
    return (uint16_t)(v | q[0]);
}
static inline uint32_t rec__get_u32(rec_cursor *c)
{
    const uint8_t *q = rec__take(c, 4);
    return q ? rec__get_u32le(q) : 0;
}
static inline uint64_t rec__get_u64(rec_cursor *c)
{
    const uint8_t *q = rec__take(c, 8);
    return q ? rec__get_u64le(q) : 0;
}
static inline double rec__get_f64(rec_cursor *c)
{
    return rec__bits_f64(rec__get_u64(c));
}
/* LEB128, at most 10 bytes and no bits beyond 64. */
static inline uint64_t rec__get_varint(rec_cursor *c)
{
    uint64_t v = 0;
    for (unsigned shift = 0; shift < 70; shift += 7) {
        if (c->bad || c->p >= c->end) {
            c->bad = 1;
            return 0;
        }
        uint8_t b = *c->p++;
        if (shift == 63 && b > 1) {
            c->bad = 1;
            return 0;
        }
        v |= (uint64_t)(b & 0x7fu) << shift;
        if (!(b & 0x80u))
            return v;
    }
    c->bad = 1;
    return 0;
}

/* k when v is exactly k / 32767.0 (bit for bit, so -0.0 is not 0), else REC_K_NONE. */
static inline int32_t rec__lever_k(double v)
{
    if (!(v >= -1.0 && v <= 1.0))
        return REC_K_NONE;
    double x = v * REC_LEVER_SCALE;
    int32_t k = (int32_t)(x < 0 ? x - 0.5 : x + 0.5);
    double back = (double)k / REC_LEVER_SCALE;
    return rec__f64_bits(back) == rec__f64_bits(v) ? k : REC_K_NONE;
}
static inline double rec__k_lever(int32_t k)
{
    return (double)k / REC_LEVER_SCALE;
}

/* ------------------------------------------------------------------------------------------
 * rec_crc.c: CRC-32 (IEEE 802.3, reflected, as zlib's crc32()). Start with crc = 0.
 */
uint32_t rec__crc_update(uint32_t crc, const void *buf, size_t n);

/* ------------------------------------------------------------------------------------------
 * rec_zstd.c: the only file that includes zstd.h. Frames are magicless, without checksum,
 * content size or dictionary id (the chunk carries the raw length and its own CRC).
 */
typedef struct rec_zstd rec_zstd;

/* A compressor (level 3, window 2^16) whose workspace is allocated here, once: it never
 * allocates afterwards. NULL on allocation failure. */
rec_zstd *rec__zstd_compressor_create(void);
/* The same for rec__zstd_stream(). */
rec_zstd *rec__zstd_stream_compressor_create(void);
/* A decompressor that accepts windows up to 2^23. NULL on allocation failure. */
rec_zstd *rec__zstd_decompressor_create(void);
void rec__zstd_destroy(rec_zstd *z); /* accepts NULL */
/* Bytes dst needs to compress n bytes. */
size_t rec__zstd_bound(size_t n);
/* Compresses src into dst (cap bytes); returns the compressed size, or 0 when compression
 * failed or did not make it smaller than n (the caller then stores the bytes raw). */
size_t rec__zstd_compress(rec_zstd *z, void *dst, size_t cap, const void *src, size_t n);
/* Decompresses src into exactly raw_len bytes at dst. Returns 0, or -1 with the reason in
 * why (the frame is malformed or its size is not raw_len). */
/* The data stream (format 2): the data chunks' payloads are the successive flushes of one
 * zstd frame, so each chunk compresses against the ones before it. rec__zstd_stream feeds
 * n bytes and flushes (returns the bytes written to dst, 0 on failure); rec__zstd_unstream
 * decodes one chunk's bytes to exactly raw_len bytes (0, or -1 with why). A context used for
 * a stream is used for nothing else. */
size_t rec__zstd_stream(rec_zstd *z, void *dst, size_t cap, const void *src, size_t n);
int rec__zstd_unstream(rec_zstd *z, void *dst, size_t raw_len, const void *src, size_t n, char *why,
                       size_t whylen);
int rec__zstd_decompress(rec_zstd *z, void *dst, size_t raw_len, const void *src, size_t n,
                         char *why, size_t whylen);

/* ------------------------------------------------------------------------------------------
 * The reader's decoded recording (rec_reader.c), walked by the player (rec_player.c).
 * Every array is in file order, which is step order.
 */
typedef struct {
    uint64_t step;
    uint32_t val;      /* index of its first lever in rec_reader.levers */
    uint32_t switches; /* when sw */
    uint8_t crane, mask, sw;
} rec_in_rec;

typedef struct {
    uint64_t step;
    rec_op op;
} rec_op_rec;

typedef struct {
    uint64_t step, hash;
} rec_hash_rec;

typedef struct {
    uint64_t step, offset;
    int chunk;
    world_inputs inputs;
} rec_kf_rec;

struct rec_reader {
    char *name;
    uint8_t *buf; /* the whole file */
    size_t len;
    rec_header h;
    char *json;
    rec_info info;
    size_t budget; /* decoded bytes still allowed */

    rec_in_rec *in;
    size_t n_in, cap_in;
    double *levers;
    size_t n_lev, cap_lev;
    rec_op_rec *ops;
    size_t n_ops, cap_ops;
    rec_event *events;
    size_t n_ev, cap_ev;
    rec_hash_rec *hashes;
    size_t n_hash, cap_hash;
    rec_kf_rec *kf;
    size_t n_kf, cap_kf;
    /* Keyframe states (n_kf * h.state_size bytes), kept only when state_size is this
     * build's sizeof(world_state); otherwise only the last one, to undo the next XOR. */
    uint8_t *states;
    size_t cap_states;
    int states_kept;
};

/* The step of a quantised lever's previous change, the predictor of form 3: a stick that
 * moves smoothly changes by about the same step every tick. The writer and the reader
 * keep it alike, per crane and axis: k - k_prev of that axis's newest change when both are
 * quantised, else 0. */
static inline int32_t rec__lever_step(int32_t k, int32_t kp)
{
    return k == REC_K_NONE || kp == REC_K_NONE ? 0 : k - kp;
}

#endif
