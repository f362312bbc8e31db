/*
 * rec_reader.c: opens a recording and decodes all of it into memory (docs/recording.md).
 *
 * A recording is small (tens of kilobytes an hour from a keyboard, a few megabytes from a
 * gamepad), so the reader reads the whole file, checks the header, and decodes every chunk
 * in file order into the arrays of record_local.h: input changes, operations, events,
 * hashes, keyframes. The player walks those arrays; nothing is decoded while playing.
 *
 * The bytes are untrusted. Every length is checked against what is left before it is used,
 * a chunk's CRC-32 is checked before its payload is looked at, decompressed sizes are
 * capped (16 MiB a chunk, and a budget for the whole file that grows with its size, so a
 * small hostile file cannot make the reader allocate gigabytes), and a chunk is decoded
 * completely or not at all. The first chunk that is truncated, fails its CRC or does not
 * decode ends the intact part: everything before it is kept and info.damaged says where.
 *
 * A closed file ends with an index chunk and a trailer that points at it. The reader takes
 * the index's counts to size its arrays once, and after decoding the chunks before it checks
 * that the index agrees (closed = 1). Without them (a crash) the chunks are read just the
 * same, up to the end of the file or the first damage.
 */
#define _POSIX_C_SOURCE 200809L

#include "record_local.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>

#define RD_PRINTF(f, a) __attribute__((format(printf, f, a)))

typedef struct {
    size_t off, total; /* offset of byte 0, whole size with the CRC */
    unsigned type;
    int z;
    size_t stored, raw;
    uint64_t start, end;
    const uint8_t *payload;
} rd_chunk;

/* What a scan carries from chunk to chunk. */
typedef struct {
    rec_zstd *z;      /* the header's JSON, keyframes, the index */
    rec_zstd *zs;     /* the data stream */
    uint8_t *scratch; /* decompressed payload */
    size_t scratch_cap;
    uint8_t *prev_state; /* the last keyframe's state when states are not kept */
    world_inputs cur;    /* the inputs in effect */
    int32_t dlast[SIM_MAX_CRANES][SIM_MAX_AXES]; /* form 3's predictor (rec__lever_step) */
    /* The chunk's previous inputs record, for REC_R_AGAIN (again_ok 0 at a chunk's start). */
    int again_ok;
    unsigned again_crane, again_mask, again_form;
    uint64_t again_gap;
    uint32_t prev_seq;
    rec_texts texts; /* event texts numbered so far */
    uint64_t prev_end;
    int n_chunks, n_plain_data;
} rd_scan;

static void set_err(char *err, size_t errlen, const char *fmt, ...) RD_PRINTF(3, 4);
static void set_err(char *err, size_t errlen, const char *fmt, ...)
{
    if (!err || !errlen)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, errlen, fmt, ap);
    va_end(ap);
}

/* ------------------------------------------------------------------------------------------
 * Arrays and the decode budget
 */

static int charge(rec_reader *r, size_t bytes)
{
    if (bytes > r->budget)
        return -1;
    r->budget -= bytes;
    return 0;
}

/* Room for one more element; NULL on allocation failure or when the budget is spent. */
static void *push(rec_reader *r, void **arr, size_t *n, size_t *cap, size_t elem)
{
    if (charge(r, elem))
        return NULL;
    if (*n == *cap) {
        size_t nc = *cap ? *cap * 2 : 64;
        if (nc > SIZE_MAX / elem)
            return NULL;
        void *p = realloc(*arr, nc * elem);
        if (!p)
            return NULL;
        *arr = p;
        *cap = nc;
    }
    return (uint8_t *)*arr + (*n)++ * elem;
}

/* Sizes an array for the count an index promises, within the budget. */
static void reserve(void **arr, size_t *cap, uint64_t want, size_t elem, size_t budget)
{
    if (want <= *cap || want > budget / elem)
        return;
    void *p = realloc(*arr, (size_t)want * elem);
    if (p) {
        *arr = p;
        *cap = (size_t)want;
    }
}

#define PUSH(r, arr, n, cap) push((r), (void **)&(r)->arr, &(r)->n, &(r)->cap, sizeof *(r)->arr)

/* ------------------------------------------------------------------------------------------
 * Header
 */

static int header_parse(rec_reader *r, rd_scan *sc, size_t *hdr_end, char *err, size_t errlen)
{
    const uint8_t *b = r->buf;
    const size_t len = r->len;
    const char *nm = r->name;
    if (len < REC_MAGIC_LEN || memcmp(b, REC_MAGIC, REC_MAGIC_LEN) != 0) {
        if (len > 0 && len < REC_MAGIC_LEN && memcmp(b, REC_MAGIC, len) == 0) {
            set_err(err, errlen, "%s: offset %zu: the header is truncated (a file of %zu bytes)",
                    nm, len, len);
            return REC_ECORRUPT;
        }
        set_err(err, errlen, "%s: offset 0: not a recording (no recording magic)", nm);
        return REC_EFORMAT;
    }
    if (len < 16) {
        if (len >= 12 && rec__get_u32le(b + 8) != REC_FORMAT_VERSION)
            goto version;
        set_err(err, errlen, "%s: offset %zu: the header is truncated (a file of %zu bytes)", nm,
                len, len);
        return REC_ECORRUPT;
    }
    if (rec__get_u32le(b + 8) != REC_FORMAT_VERSION)
        goto version;
    uint32_t hlen = rec__get_u32le(b + 12);
    if (hlen < REC_HDR_FIXED - 16 || hlen > REC_HEADER_MAX) {
        set_err(err, errlen, "%s: offset 12: header length %" PRIu32 " is not possible", nm, hlen);
        return REC_ECORRUPT;
    }
    if ((size_t)hlen + 20 > len) {
        set_err(err, errlen,
                "%s: offset 12: the header of %" PRIu32
                " bytes runs past the end of the file (%zu bytes): truncated",
                nm, hlen + 20u, len);
        return REC_ECORRUPT;
    }
    size_t crc_at = 16 + (size_t)hlen;
    uint32_t stored = rec__get_u32le(b + crc_at), computed = rec__crc_update(0, b, crc_at);
    if (stored != computed) {
        set_err(err, errlen,
                "%s: offset %zu: header CRC mismatch (stored %08" PRIx32 ", computed %08" PRIx32
                "): the header is damaged",
                nm, crc_at, stored, computed);
        return REC_ECORRUPT;
    }
    *hdr_end = crc_at + 4;

    rec_header *h = &r->h;
    rec_cursor c = rec__cursor(b + 16, hlen);
    h->format_version = REC_FORMAT_VERSION;
    h->protocol_version = rec__get_u32(&c);
    h->state_size = rec__get_u32(&c);
    h->session_id = rec__get_u32(&c);
    h->keyframe_steps = rec__get_u32(&c);
    h->hash_steps = rec__get_u32(&c);
    h->start_unix_ms = rec__get_u64(&c);
    h->parent_step = rec__get_u64(&c);
    h->tick_hz = rec__get_f64(&c);
    h->dt = rec__get_f64(&c);
    /* The fixed part fits: hlen >= REC_HDR_FIXED - 16 was checked. */
    if (h->state_size == 0 || h->state_size > REC_STATE_MAX) {
        set_err(err, errlen, "%s: offset 20: state size %" PRIu32 " is not possible", nm,
                h->state_size);
        return REC_ECORRUPT;
    }
    if (h->keyframe_steps == 0 || h->hash_steps == 0) {
        set_err(err, errlen, "%s: offset 28: keyframe and hash intervals must not be 0", nm);
        return REC_ECORRUPT;
    }
    if (!(h->dt > 0 && h->dt < 1e9)) {
        set_err(err, errlen, "%s: offset 60: dt %g is not a positive time step", nm, h->dt);
        return REC_ECORRUPT;
    }
#define HDR_OFF ((size_t)(c.p - b))
#define HDR_BAD(...)                                                                               \
    do {                                                                                           \
        char what_[256];                                                                           \
        snprintf(what_, sizeof what_, __VA_ARGS__);                                                \
        set_err(err, errlen, "%s: offset %zu: %s", nm, at, what_);                                 \
        return REC_ECORRUPT;                                                                       \
    } while (0)
    size_t at = HDR_OFF;
    uint64_t l = rec__get_varint(&c);
    const uint8_t *s = c.bad || l >= REC_BUILD_LEN ? NULL : rec__take(&c, (size_t)l);
    if (!s)
        HDR_BAD("build id: bad length");
    memcpy(h->build_id, s, (size_t)l);
    at = HDR_OFF;
    l = rec__get_varint(&c);
    s = c.bad || l >= REC_PARENT_LEN ? NULL : rec__take(&c, (size_t)l);
    if (!s)
        HDR_BAD("parent: bad length");
    memcpy(h->parent, s, (size_t)l);
    at = HDR_OFF;
    unsigned ns = rec__get_u8(&c);
    if (c.bad || ns > REC_MAX_SEATS)
        HDR_BAD("%u seats, at most %d", ns, REC_MAX_SEATS);
    h->n_seats = (int)ns;
    for (unsigned i = 0; i < ns; i++) {
        h->seats[i].role = rec__get_u8(&c);
        h->seats[i].crane = (int8_t)rec__get_u8(&c);
        h->seats[i].capacity = rec__get_u8(&c);
    }
    at = HDR_OFF;
    unsigned coding = rec__get_u8(&c);
    uint64_t jlen = rec__get_varint(&c);
    uint64_t slen = coding == 1 ? rec__get_varint(&c) : jlen;
    if (c.bad || coding > 1)
        HDR_BAD("scenario JSON: bad coding or truncated");
    if (jlen > REC_HEADER_MAX || slen > rec__left(&c))
        HDR_BAD("scenario JSON: length %" PRIu64 " (stored %" PRIu64 ") is not possible", jlen,
                slen);
    s = rec__take(&c, (size_t)slen);
    if (charge(r, (size_t)jlen + 1) || !(r->json = malloc((size_t)jlen + 1))) {
        set_err(err, errlen, "%s: %s", nm, rec_strerror(REC_ENOMEM));
        return REC_ENOMEM;
    }
    if (coding == 1) {
        char why[160];
        if (rec__zstd_decompress(sc->z, r->json, (size_t)jlen, s, (size_t)slen, why, sizeof why))
            HDR_BAD("scenario JSON: %s", why);
    } else if (jlen) {
        memcpy(r->json, s, (size_t)jlen);
    }
    r->json[jlen] = '\0';
    h->scenario_json = r->json;
    h->scenario_len = (size_t)jlen;
    /* Bytes after the JSON, up to the CRC, are left for fields a later revision adds. */
    return 0;
#undef HDR_BAD
#undef HDR_OFF
version:
    set_err(err, errlen, "%s: offset 8: format version %" PRIu32 ", this build reads %d", nm,
            rec__get_u32le(b + 8), REC_FORMAT_VERSION);
    return REC_EVERSION;
}

/* ------------------------------------------------------------------------------------------
 * Chunks
 */

static int chunk_frame(const rec_reader *r, size_t off, uint64_t prev_end, rd_chunk *ck, char *why,
                       size_t whylen)
{
    rec_cursor c = rec__cursor(r->buf + off, r->len - off);
    unsigned b0 = rec__get_u8(&c);
    if ((b0 & REC_SYNC_MASK) != REC_SYNC || (b0 & REC_CHUNK_TYPE) == 0) {
        snprintf(why, whylen, "no chunk starts here (byte 0x%02x)", b0);
        return -1;
    }
    ck->off = off;
    ck->type = b0 & REC_CHUNK_TYPE;
    ck->z = (b0 & REC_CHUNK_ZSTD) != 0;
    uint64_t stored = rec__get_varint(&c);
    uint64_t raw = ck->z ? rec__get_varint(&c) : stored;
    uint64_t gap = (b0 & REC_CHUNK_GAP) ? rec__get_varint(&c) : 0;
    uint64_t span = rec__get_varint(&c);
    if (c.bad) {
        snprintf(why, whylen, "truncated chunk header");
        return -1;
    }
    if (stored > REC_CHUNK_MAX || raw > REC_CHUNK_MAX || (ck->z && raw == 0)) {
        snprintf(why, whylen, "bad length (stored %" PRIu64 ", raw %" PRIu64 " bytes)", stored,
                 raw);
        return -1;
    }
    if (gap > UINT64_MAX - prev_end || span > UINT64_MAX - prev_end - gap) {
        snprintf(why, whylen, "bad step span");
        return -1;
    }
    ck->start = prev_end + gap;
    ck->end = ck->start + span;
    size_t head = (size_t)(c.p - (r->buf + off));
    if (stored + 4 > rec__left(&c)) {
        snprintf(why, whylen, "truncated: the chunk needs %" PRIu64 " bytes, the file has %zu left",
                 head + stored + 4, r->len - off);
        return -1;
    }
    ck->stored = (size_t)stored;
    ck->raw = (size_t)raw;
    ck->payload = c.p;
    ck->total = head + ck->stored + 4;
    uint32_t want = rec__get_u32le(ck->payload + ck->stored);
    uint32_t got = rec__crc_update(0, r->buf + off, head + ck->stored);
    if (want != got) {
        snprintf(why, whylen, "CRC mismatch (stored %08" PRIx32 ", computed %08" PRIx32 ")", want,
                 got);
        return -1;
    }
    return 0;
}

/* The payload as raw bytes: itself, or decompressed into the scan's scratch buffer. */
static const uint8_t *chunk_payload(rec_reader *r, rd_scan *sc, const rd_chunk *ck, char *why,
                                    size_t whylen)
{
    if (!ck->z)
        return ck->payload;
    if (charge(r, ck->raw)) {
        snprintf(why, whylen, "decodes to more than a reader allows for a file of %zu bytes",
                 r->len);
        return NULL;
    }
    if (ck->raw > sc->scratch_cap) {
        uint8_t *p = realloc(sc->scratch, ck->raw);
        if (!p) {
            snprintf(why, whylen, "out of memory for %zu bytes", ck->raw);
            return NULL;
        }
        sc->scratch = p;
        sc->scratch_cap = ck->raw;
    }
    int rc =
        ck->type == REC_CHUNK_DATA
            ? rec__zstd_unstream(sc->zs, sc->scratch, ck->raw, ck->payload, ck->stored, why, whylen)
            : rec__zstd_decompress(sc->z, sc->scratch, ck->raw, ck->payload, ck->stored, why,
                                   whylen);
    if (rc)
        return NULL;
    return sc->scratch;
}

/* A lever in the wide form: int16 k, or the escape and 8 raw bytes. */
static double get_lever_wide(rec_cursor *c)
{
    int32_t k = (int16_t)rec__get_u16(c);
    if (k == REC_LEVER_ESCAPE)
        return rec__get_f64(c);
    return rec__k_lever(k);
}

/* A text, literal or numbered, into dst (REC_TEXT_LEN bytes, terminated). */
static int get_text(rec_cursor *c, rec_texts *t, char *dst)
{
    uint64_t code = rec__get_varint(c), l = code >> 1;
    if (c->bad)
        return -1;
    if (code & 1u) {
        if (l >= (uint64_t)t->n)
            return -1;
        memcpy(dst, t->s[l], t->len[l]);
        dst[t->len[l]] = '\0';
        return 0;
    }
    const uint8_t *s = l >= REC_TEXT_LEN ? NULL : rec__take(c, (size_t)l);
    if (!s)
        return -1;
    memcpy(dst, s, (size_t)l);
    dst[l] = '\0';
    if (l && t->n < REC_TEXTS) {
        memcpy(t->s[t->n], s, (size_t)l);
        t->len[t->n++] = (uint8_t)l;
    }
    return 0;
}

#define BAD(...)                                                                                   \
    do {                                                                                           \
        snprintf(why, whylen, __VA_ARGS__);                                                        \
        return -1;                                                                                 \
    } while (0)

static int decode_inputs(rec_reader *r, rd_scan *sc, rec_cursor *c, unsigned tag, uint64_t step,
                         char *why, size_t whylen)
{
    unsigned crane, form, mask;
    if ((tag & REC_TAG_TYPE) == REC_R_AGAIN) {
        if (!sc->again_ok || (tag & ~REC_TAG_TYPE))
            BAD("'again' with no inputs record before it in the chunk, or reserved bits set");
        crane = sc->again_crane;
        form = sc->again_form;
        mask = sc->again_mask;
        tag = REC_R_INPUTS | crane << REC_IN_CRANE_SHIFT | form << REC_IN_FORM_SHIFT;
    } else {
        crane = (tag >> REC_IN_CRANE_SHIFT) & 3u;
        form = tag >> REC_IN_FORM_SHIFT;
        mask = rec__get_u8(c);
    }
    if (crane >= SIM_MAX_CRANES)
        BAD("inputs of crane %u", crane);
    unsigned wide = form == REC_FORM_MIXED ? rec__get_u8(c) : form == REC_FORM_WIDE ? mask : 0;
    if (form > REC_FORM_PREDICTED || (wide & ~mask) ||
        (form == REC_FORM_MIXED && (wide == 0 || wide == mask)) || (!mask && !(tag & REC_IN_SW)) ||
        (form == REC_FORM_PREDICTED && !mask))
        BAD("inputs: bad axis masks");
    rec_in_rec *ir = PUSH(r, in, n_in, cap_in);
    if (!ir)
        BAD("decodes to more than a reader allows for a file of %zu bytes", r->len);
    ir->step = step;
    ir->crane = (uint8_t)crane;
    ir->mask = (uint8_t)mask;
    ir->sw = (tag & REC_IN_SW) != 0;
    ir->switches = 0;
    if (r->n_lev > UINT32_MAX - SIM_MAX_AXES)
        BAD("too many levers");
    ir->val = (uint32_t)r->n_lev;
    crane_input *ci = &sc->cur.crane[crane];
    for (int a = 0; a < SIM_MAX_AXES; a++) {
        if (!(mask & (1u << a)))
            continue;
        double v;
        int32_t kp = rec__lever_k(ci->lever[a]);
        if (wide & (1u << a)) {
            v = get_lever_wide(c);
        } else {
            int64_t k = (int64_t)kp + rec__unzigzag(rec__get_u8(c)) +
                        (form == REC_FORM_PREDICTED ? sc->dlast[crane][a] : 0);
            if (kp == REC_K_NONE || k < -REC_LEVER_SCALE || k > REC_LEVER_SCALE)
                BAD("inputs: a one-byte lever step from a lever that is not k/32767");
            v = rec__k_lever((int32_t)k);
        }
        sc->dlast[crane][a] = rec__lever_step(rec__lever_k(v), kp);
        double *slot = PUSH(r, levers, n_lev, cap_lev);
        if (!slot)
            BAD("decodes to more than a reader allows for a file of %zu bytes", r->len);
        *slot = v;
        ci->lever[a] = v;
    }
    if (ir->sw) {
        uint64_t sw = rec__get_varint(c);
        if (sw > UINT32_MAX)
            BAD("inputs: switches %" PRIu64, sw);
        ir->switches = ci->switches = (uint32_t)sw;
    }
    sc->again_ok = mask && (form == REC_FORM_NARROW || form == REC_FORM_PREDICTED);
    sc->again_crane = crane;
    sc->again_mask = mask;
    sc->again_form = form;
    return 0;
}

static int decode_op(rec_reader *r, rec_cursor *c, unsigned tag, uint64_t step, char *why,
                     size_t whylen)
{
    unsigned kind = (tag >> REC_OP_SHIFT) & 7u;
    if ((tag & 0xc0u) || kind < REC_OP_WIND || kind > REC_OP_LMI_DRIFT)
        BAD("unknown operation %u", kind);
    rec_op op;
    memset(&op, 0, sizeof op);
    int gusts = kind == REC__OP_WIND_GUSTS;
    op.kind = gusts ? REC_OP_WIND : (rec_op_kind)kind;
    switch (op.kind) {
    case REC_OP_WIND:
        op.wind.speed_mps = rec__get_f64(c);
        op.wind.direction_rad = rec__get_f64(c);
        op.wind.gust_amp_mps = rec__get_f64(c);
        op.wind.gust_period_s = rec__get_f64(c);
        op.wind.air_density = rec__get_f64(c);
        if (gusts) {
            op.wind.turb_sigma_mps = rec__get_f64(c);
            op.wind.turb_length_m = rec__get_f64(c);
            uint64_t seed = rec__get_varint(c);
            if (seed > UINT32_MAX)
                BAD("turbulence seed %" PRIu64 " is larger than 32 bits", seed);
            op.wind.turb_seed = (uint32_t)seed;
            op.wind.gust_start_s = rec__get_f64(c);
            op.wind.gust_rise_s = rec__get_f64(c);
            op.wind.gust_peak_mps = rec__get_f64(c);
            op.wind.gust_duration_s = rec__get_f64(c);
        }
        break;
    case REC_OP_HEAVE_COMP: {
        int64_t mode = rec__unzigzag(rec__get_varint(c));
        op.mode = mode < INT32_MIN || mode > INT32_MAX ? -1 : (int)mode;
        op.lag_s = rec__get_f64(c);
        break;
    }
    case REC_OP_CHART: {
        int64_t cr = rec__unzigzag(rec__get_varint(c)), ch = rec__unzigzag(rec__get_varint(c));
        op.crane = cr < INT32_MIN || cr > INT32_MAX ? -1 : (int)cr;
        op.chart = ch < INT32_MIN || ch > INT32_MAX ? -1 : (int)ch;
        break;
    }
    case REC_OP_RESET:
        break;
    case REC_OP_LMI_DRIFT: {
        int64_t cr = rec__unzigzag(rec__get_varint(c));
        op.crane = cr < INT32_MIN || cr > INT32_MAX ? -2 : (int)cr;
        op.drift_pct = rec__get_f64(c);
        break;
    }
    }
    rec_op_rec *o = PUSH(r, ops, n_ops, cap_ops);
    if (!o)
        BAD("decodes to more than a reader allows for a file of %zu bytes", r->len);
    o->step = step;
    o->op = op;
    return 0;
}

static int decode_event(rec_reader *r, rd_scan *sc, rec_cursor *c, unsigned tag, uint64_t step,
                        char *why, size_t whylen)
{
    if (tag & 0xc0u)
        BAD("event: reserved bits set");
    rec_event *e = PUSH(r, events, n_ev, cap_ev);
    if (!e)
        BAD("decodes to more than a reader allows for a file of %zu bytes", r->len);
    memset(e, 0, sizeof *e);
    e->type = rec__get_u8(c);
    e->seq = (uint32_t)(sc->prev_seq + (uint64_t)rec__unzigzag(rec__get_varint(c)));
    if (get_text(c, &sc->texts, e->a) || get_text(c, &sc->texts, e->b)) {
        r->n_ev--;
        BAD("event: bad text");
    }
    if (tag & REC_EV_POINT) {
        e->point.x = rec__get_f64(c);
        e->point.y = rec__get_f64(c);
        e->point.z = rec__get_f64(c);
    }
    if (tag & REC_EV_VALUE)
        e->value = rec__get_f64(c);
    uint64_t back = (tag & REC_EV_BACK) ? rec__get_varint(c) : 0;
    if (back > step) {
        r->n_ev--;
        BAD("event: tick before 0");
    }
    e->tick = step - back;
    sc->prev_seq = e->seq;
    return 0;
}

/* A data chunk's records. On failure the caller rolls the arrays back to before it. */
static int decode_data(rec_reader *r, rd_scan *sc, const rd_chunk *ck, const uint8_t *p, size_t n,
                       char *why, size_t whylen)
{
    rec_cursor c = rec__cursor(p, n);
    uint64_t step = ck->start;
    sc->again_ok = 0;
    for (int k = 0; rec__left(&c) > 0; k++) {
        const size_t at = (size_t)(c.p - p);
        char what[160];
        unsigned tag = rec__get_u8(&c);
        int again = (tag & REC_TAG_TYPE) == REC_R_AGAIN;
        uint64_t d = again ? sc->again_gap : rec__get_varint(&c);
        if (c.bad || d > ck->end - step) {
            snprintf(why, whylen, "record %d (payload byte %zu): %s", k, at,
                     c.bad ? "truncated" : "step after the chunk's end");
            return -1;
        }
        step += d;
        int rc = -1;
        switch (tag & REC_TAG_TYPE) {
        case REC_R_INPUTS:
        case REC_R_AGAIN:
            rc = decode_inputs(r, sc, &c, tag, step, what, sizeof what);
            if (rc == 0)
                sc->again_gap = d;
            break;
        case REC_R_OP:
            rc = decode_op(r, &c, tag, step, what, sizeof what);
            break;
        case REC_R_EVENT:
            rc = decode_event(r, sc, &c, tag, step, what, sizeof what);
            break;
        case REC_R_HASH: {
            rec_hash_rec *hr = (tag & ~REC_TAG_TYPE) ? NULL : PUSH(r, hashes, n_hash, cap_hash);
            if (hr) {
                hr->step = step;
                hr->hash = rec__get_u64(&c);
                rc = 0;
            } else {
                snprintf(what, sizeof what, "hash: %s",
                         (tag & ~REC_TAG_TYPE) ? "reserved bits set" : "over the budget");
            }
            break;
        }
        default:
            snprintf(what, sizeof what, "unknown record type %u", tag & REC_TAG_TYPE);
        }
        if (rc == 0 && c.bad)
            snprintf(what, sizeof what, "truncated");
        if (rc != 0 || c.bad) {
            snprintf(why, whylen, "record %d (payload byte %zu): %s", k, at, what);
            return -1;
        }
    }
    return 0;
}

static int decode_keyframe(rec_reader *r, rd_scan *sc, const rd_chunk *ck, const uint8_t *p,
                           size_t n, char *why, size_t whylen)
{
    if (ck->end != ck->start)
        BAD("a keyframe spans no steps");
    if (r->n_kf > 0 && ck->start <= r->kf[r->n_kf - 1].step)
        BAD("keyframe at step %" PRIu64 " after one at %" PRIu64, ck->start,
            r->kf[r->n_kf - 1].step);
    rec_cursor c = rec__cursor(p, n);
    unsigned flags = rec__get_u8(&c);
    uint64_t nc = rec__get_varint(&c);
    if (c.bad || (flags & ~REC_KF_XOR) || nc > SIM_MAX_CRANES)
        BAD("keyframe: bad flags or crane count");
    if ((flags & REC_KF_XOR) && r->n_kf == 0)
        BAD("keyframe: stored against a keyframe that is not there");
    world_inputs in;
    memset(&in, 0, sizeof in);
    for (uint64_t ci = 0; ci < nc; ci++) {
        unsigned mask = rec__get_u8(&c);
        for (int a = 0; a < SIM_MAX_AXES; a++)
            if (mask & (1u << a))
                in.crane[ci].lever[a] = get_lever_wide(&c);
        uint64_t sw = rec__get_varint(&c);
        if (sw > UINT32_MAX)
            c.bad = 1;
        in.crane[ci].switches = (uint32_t)sw;
    }
    const size_t ss = r->h.state_size;
    if (c.bad || rec__left(&c) != ss)
        BAD("keyframe: %zu bytes of state where the header says %zu", rec__left(&c), ss);
    uint8_t *dst;
    if (r->states_kept) {
        if ((r->n_kf + 1) * ss > r->cap_states) {
            size_t nc2 = r->cap_states ? r->cap_states * 2 : 16 * ss;
            uint8_t *q = charge(r, ss) ? NULL : realloc(r->states, nc2);
            if (!q)
                BAD("decodes to more than a reader allows for a file of %zu bytes", r->len);
            r->states = q;
            r->cap_states = nc2;
        } else if (charge(r, ss)) {
            BAD("decodes to more than a reader allows for a file of %zu bytes", r->len);
        }
        dst = r->states + r->n_kf * ss;
    } else {
        dst = sc->prev_state;
    }
    const uint8_t *src = c.p, *prev = r->states_kept && r->n_kf ? dst - ss : sc->prev_state;
    if (flags & REC_KF_XOR)
        for (size_t i = 0; i < ss; i++)
            dst[i] = src[i] ^ prev[i];
    else
        memcpy(dst, src, ss);
    if (r->states_kept) {
        uint64_t tick;
        memcpy(&tick, dst + offsetof(world_state, tick), sizeof tick);
        if (tick != ck->start)
            BAD("keyframe: the state's tick %" PRIu64 " is not the chunk's step %" PRIu64, tick,
                ck->start);
    }
    rec_kf_rec *kf = PUSH(r, kf, n_kf, cap_kf);
    if (!kf)
        BAD("decodes to more than a reader allows for a file of %zu bytes", r->len);
    kf->step = ck->start;
    kf->offset = ck->off;
    kf->chunk = sc->n_chunks;
    kf->inputs = in;
    sc->cur = in;
    return 0;
}

typedef struct {
    uint64_t last_step, n_chunks, n_inputs, n_ops, n_events, n_hashes, n_keyframes, n_listed;
} rd_index;

static int index_parse(const uint8_t *p, size_t n, rd_index *ix, rec_cursor *rest)
{
    rec_cursor c = rec__cursor(p, n);
    ix->last_step = rec__get_varint(&c);
    ix->n_chunks = rec__get_varint(&c);
    ix->n_inputs = rec__get_varint(&c);
    ix->n_ops = rec__get_varint(&c);
    ix->n_events = rec__get_varint(&c);
    ix->n_hashes = rec__get_varint(&c);
    ix->n_keyframes = rec__get_varint(&c);
    ix->n_listed = rec__get_varint(&c);
    *rest = c;
    return c.bad || ix->n_listed > ix->n_keyframes ? -1 : 0;
}

/* Does the index agree with what was decoded before it? */
static int index_check(const rec_reader *r, const rd_scan *sc, const uint8_t *p, size_t n,
                       char *why, size_t whylen)
{
    rd_index ix;
    rec_cursor c;
    if (index_parse(p, n, &ix, &c))
        BAD("the index is malformed");
    if (ix.n_chunks != (uint64_t)sc->n_chunks || ix.n_inputs != r->n_in || ix.n_ops != r->n_ops ||
        ix.n_events != r->n_ev || ix.n_hashes != r->n_hash || ix.n_keyframes != r->n_kf ||
        ix.last_step < sc->prev_end)
        BAD("the index does not match the chunks before it (%" PRIu64 " chunks, %" PRIu64
            " keyframes listed; %d and %zu read)",
            ix.n_chunks, ix.n_keyframes, sc->n_chunks, r->n_kf);
    uint64_t step = 0, off = 0;
    for (uint64_t i = 0; i < ix.n_listed; i++) {
        step += rec__get_varint(&c);
        off += rec__get_varint(&c);
        if (c.bad || step != r->kf[i].step || off != r->kf[i].offset)
            BAD("the index's keyframe %" PRIu64 " does not match the file", i);
    }
    if (rec__left(&c) != 0)
        BAD("the index has %zu bytes too many", rec__left(&c));
    return 0;
}

static void damage(rec_reader *r, size_t off, int chunk, const char *what)
{
    r->info.damaged = 1;
    snprintf(r->info.damage, sizeof r->info.damage, "offset %zu, chunk %d: %s", off, chunk, what);
}

/* Sizes the arrays from the index, when the trailer leads to one. Only a hint: the chunks
 * are decoded and checked against it all the same. */
static void index_hint(rec_reader *r, rd_scan *sc, size_t hdr_end)
{
    if (r->len < hdr_end + REC_TRAILER_LEN ||
        memcmp(r->buf + r->len - 4, REC_TRAILER_MAGIC, 4) != 0)
        return;
    uint64_t io = rec__get_u64le(r->buf + r->len - REC_TRAILER_LEN);
    if (io < hdr_end || io >= r->len - REC_TRAILER_LEN)
        return;
    rd_chunk ck;
    char why[160];
    if (chunk_frame(r, (size_t)io, 0, &ck, why, sizeof why) || ck.type != REC_CHUNK_INDEX)
        return;
    size_t saved = r->budget;
    const uint8_t *p = chunk_payload(r, sc, &ck, why, sizeof why);
    r->budget = saved;
    rd_index ix;
    rec_cursor c;
    if (!p || index_parse(p, ck.raw, &ix, &c))
        return;
    size_t b = r->budget / 2;
    reserve((void **)&r->in, &r->cap_in, ix.n_inputs, sizeof *r->in, b);
    reserve((void **)&r->ops, &r->cap_ops, ix.n_ops, sizeof *r->ops, b);
    reserve((void **)&r->events, &r->cap_ev, ix.n_events, sizeof *r->events, b);
    reserve((void **)&r->hashes, &r->cap_hash, ix.n_hashes, sizeof *r->hashes, b);
    reserve((void **)&r->kf, &r->cap_kf, ix.n_keyframes, sizeof *r->kf, b);
    if (r->states_kept && ix.n_keyframes && ix.n_keyframes <= b / r->h.state_size)
        reserve((void **)&r->states, &r->cap_states, ix.n_keyframes * r->h.state_size, 1, b);
}

/* Reads chunk after chunk from hdr_end to the end of the file or the first damage. */
static int scan(rec_reader *r, rd_scan *sc, size_t off)
{
    char why[200];
    while (off < r->len) {
        const int k = sc->n_chunks;
        rd_chunk ck;
        if (chunk_frame(r, off, sc->prev_end, &ck, why, sizeof why)) {
            damage(r, off, k, why);
            return 0;
        }
        if (k == 0 && ck.type != REC_CHUNK_KEYFRAME) {
            damage(r, off, k, "the first chunk is not a keyframe");
            return 0;
        }
        /* Each chunk is all or nothing: note the arrays' ends and the running state. */
        size_t n_in = r->n_in, n_lev = r->n_lev, n_ops = r->n_ops, n_ev = r->n_ev;
        size_t n_hash = r->n_hash, n_kf = r->n_kf;
        world_inputs cur = sc->cur;
        uint32_t prev_seq = sc->prev_seq;
        int n_texts = sc->texts.n;
        const uint8_t *p = chunk_payload(r, sc, &ck, why, sizeof why);
        int rc = p ? 0 : -1;
        if (p && ck.type == REC_CHUNK_DATA)
            rc = decode_data(r, sc, &ck, p, ck.raw, why, sizeof why);
        else if (p && ck.type == REC_CHUNK_KEYFRAME)
            rc = decode_keyframe(r, sc, &ck, p, ck.raw, why, sizeof why);
        else if (p && ck.type == REC_CHUNK_INDEX) {
            if (index_check(r, sc, p, ck.raw, why, sizeof why)) {
                damage(r, off, k, why);
                return 0;
            }
            size_t t = off + ck.total;
            if (r->len - t != REC_TRAILER_LEN || memcmp(r->buf + t + 8, REC_TRAILER_MAGIC, 4) ||
                rec__get_u64le(r->buf + t) != off) {
                damage(r, t, k + 1, "no valid trailer after the index");
                return 0;
            }
            rd_index ix;
            rec_cursor c;
            index_parse(p, ck.raw, &ix, &c);
            sc->n_chunks++;
            r->info.closed = 1;
            r->info.last_step = ix.last_step;
            return 0;
        }
        if (rc) {
            r->n_in = n_in, r->n_lev = n_lev, r->n_ops = n_ops, r->n_ev = n_ev;
            r->n_hash = n_hash, r->n_kf = n_kf;
            sc->cur = cur;
            sc->prev_seq = prev_seq;
            sc->texts.n = n_texts;
            damage(r, off, k, why);
            return 0;
        }
        sc->prev_end = ck.end;
        sc->n_chunks++;
        sc->n_plain_data += ck.type == REC_CHUNK_DATA && !ck.z;
        off += ck.total;
    }
    return 0;
}

#undef BAD

/* Events in ascending tick, as the player finds them. The writer files them in that order;
 * a file that does not is sorted here (stable, so file order stays among equal ticks). */
static int sort_events(rec_reader *r)
{
    size_t n = r->n_ev;
    int sorted = 1;
    for (size_t i = 1; i < n && sorted; i++)
        sorted = r->events[i].tick >= r->events[i - 1].tick;
    if (sorted)
        return 0;
    rec_event *tmp = malloc(n * sizeof *tmp);
    if (!tmp)
        return -1;
    rec_event *a = r->events, *b = tmp;
    for (size_t w = 1; w < n; w *= 2) {
        for (size_t lo = 0; lo < n; lo += 2 * w) {
            size_t mid = lo + w < n ? lo + w : n, hi = lo + 2 * w < n ? lo + 2 * w : n;
            size_t i = lo, j = mid, o = lo;
            while (i < mid && j < hi)
                b[o++] = a[j].tick < a[i].tick ? a[j++] : a[i++];
            while (i < mid)
                b[o++] = a[i++];
            while (j < hi)
                b[o++] = a[j++];
        }
        rec_event *t = a;
        a = b;
        b = t;
    }
    if (a != r->events)
        memcpy(r->events, a, n * sizeof *a);
    free(tmp);
    return 0;
}

static int to_int(size_t n)
{
    return n > INT32_MAX ? INT32_MAX : (int)n;
}

/* Takes buf (malloc'd, len bytes) whatever happens. */
static int open_buf(rec_reader **out, uint8_t *buf, size_t len, const char *name,
                    const char *build_id, char *err, size_t errlen)
{
    rec_reader *r = calloc(1, sizeof *r);
    size_t nl = strlen(name);
    if (!r || !(r->name = malloc(nl + 1))) {
        free(r);
        free(buf);
        set_err(err, errlen, "%s: %s", name, rec_strerror(REC_ENOMEM));
        return REC_ENOMEM;
    }
    memcpy(r->name, name, nl + 1);
    r->buf = buf;
    r->len = len;
    r->budget = REC_BUDGET_BASE;
    r->budget += len > (SIZE_MAX - r->budget) / REC_BUDGET_PER_BYTE ? SIZE_MAX - r->budget
                                                                    : len * REC_BUDGET_PER_BYTE;
    rd_scan sc;
    memset(&sc, 0, sizeof sc);
    sc.z = rec__zstd_decompressor_create();
    sc.zs = rec__zstd_decompressor_create();
    if (!sc.z || !sc.zs) {
        set_err(err, errlen, "%s: %s", name, rec_strerror(REC_ENOMEM));
        rec_reader_close(r);
        return REC_ENOMEM;
    }
    size_t hdr_end = 0;
    int rc = header_parse(r, &sc, &hdr_end, err, errlen);
    if (rc == 0) {
        r->states_kept = r->h.state_size == sizeof(world_state);
        if (!r->states_kept && !(sc.prev_state = calloc(1, r->h.state_size)))
            rc = REC_ENOMEM;
    }
    if (rc == 0) {
        index_hint(r, &sc, hdr_end);
        scan(r, &sc, hdr_end);
        if (sort_events(r))
            rc = REC_ENOMEM;
    }
    rec__zstd_destroy(sc.z);
    rec__zstd_destroy(sc.zs);
    free(sc.scratch);
    free(sc.prev_state);
    if (rc) {
        if (rc == REC_ENOMEM)
            set_err(err, errlen, "%s: %s", name, rec_strerror(REC_ENOMEM));
        rec_reader_close(r);
        return rc;
    }
    rec_info *in = &r->info;
    in->n_chunks = sc.n_chunks;
    in->n_plain_data = sc.n_plain_data;
    in->n_keyframes = to_int(r->n_kf);
    in->n_hashes = to_int(r->n_hash);
    in->n_events = to_int(r->n_ev);
    in->n_inputs = to_int(r->n_in);
    in->n_ops = to_int(r->n_ops);
    in->file_bytes = len;
    in->first_step = r->n_kf ? r->kf[0].step : 0;
    if (!in->closed)
        in->last_step = sc.prev_end;
    if (in->last_step < in->first_step)
        in->last_step = in->first_step;
    in->other_build = build_id && build_id[0] && r->h.build_id[0] &&
                      strncmp(build_id, r->h.build_id, REC_BUILD_LEN) != 0;
    set_err(err, errlen, "%s", "");
    *out = r;
    return 0;
}

int rec_reader_open(rec_reader **out, const char *path, const char *build_id, char *err,
                    size_t errlen)
{
    set_err(err, errlen, "%s", "");
    if (!out || !path) {
        set_err(err, errlen, "rec_reader_open: %s", rec_strerror(REC_EINVAL));
        return REC_EINVAL;
    }
    *out = NULL;
    size_t len = 0;
    char *buf = sim_read_file(path, REC_FILE_MAX, &len);
    if (!buf) {
        int e = errno;
        if (e == EFBIG)
            set_err(err, errlen, "%s: larger than %u MiB, too large for a recording", path,
                    REC_FILE_MAX >> 20);
        else
            set_err(err, errlen, "%s: cannot read the recording: %s", path, strerror(e));
        return e == ENOMEM ? REC_ENOMEM : REC_EIO;
    }
    return open_buf(out, (uint8_t *)buf, len, path, build_id, err, errlen);
}

int rec_reader_open_mem(rec_reader **out, const uint8_t *buf, size_t len, const char *name,
                        const char *build_id, char *err, size_t errlen)
{
    set_err(err, errlen, "%s", "");
    if (!out || (!buf && len)) {
        set_err(err, errlen, "rec_reader_open_mem: %s", rec_strerror(REC_EINVAL));
        return REC_EINVAL;
    }
    *out = NULL;
    if (!name)
        name = "(memory)";
    uint8_t *copy = malloc(len ? len : 1);
    if (!copy) {
        set_err(err, errlen, "%s: %s", name, rec_strerror(REC_ENOMEM));
        return REC_ENOMEM;
    }
    if (len)
        memcpy(copy, buf, len);
    return open_buf(out, copy, len, name, build_id, err, errlen);
}

void rec_reader_close(rec_reader *r)
{
    if (!r)
        return;
    free(r->name);
    free(r->buf);
    free(r->json);
    free(r->in);
    free(r->levers);
    free(r->ops);
    free(r->events);
    free(r->hashes);
    free(r->kf);
    free(r->states);
    free(r);
}

const rec_header *rec_reader_header(const rec_reader *r)
{
    return r ? &r->h : NULL;
}

const rec_info *rec_reader_info(const rec_reader *r)
{
    return r ? &r->info : NULL;
}

const rec_event *rec_reader_events(const rec_reader *r, int *n)
{
    if (n)
        *n = r ? to_int(r->n_ev) : 0;
    return r ? r->events : NULL;
}
