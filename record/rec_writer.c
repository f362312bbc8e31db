/*
 * rec_writer.c: writes a recording as a session runs (docs/recording.md has the bytes).
 *
 * rec_writer_open() writes the header and the first keyframe; then records (inputs that
 * changed, world operations, events, state hashes) collect in a 64 kB buffer until the
 * caller flushes (about once a second) or the buffer fills, and each flush is one chunk:
 * one writev() of its header, its payload (zstd when that is smaller, raw otherwise) and its
 * CRC-32. A flush with nothing buffered writes nothing. Keyframes go into chunks of their own,
 * after the records before them, so the file is in step order. rec_writer_close() adds the index
 * and the trailer.
 *
 * The calls made at every step are kept to what must happen then. rec_writer_inputs()
 * copies the inputs, step and all, into a log, and rec_writer_after_step() only compares the
 * tick with the next one that carries a hash or a keyframe; the log is encoded into records
 * (the comparison with the inputs in effect, the lever coding) at the next flush, hash,
 * keyframe, operation or event, or when it fills, in the order of the calls, so the file's
 * bytes are those of encoding each call at once. A server steps hundreds of sessions
 * between two steps of one of them, so each session's recorder state has left the CPU's
 * caches by its next step: the per-step path touches one cache line of it (the first of
 * struct rec_writer) and writes the log, where encoding each step touched about a dozen.
 *
 * Everything is allocated in rec_writer_open(), zstd's workspace included (rec_zstd.c), so
 * a session's tick never allocates. The file is written with plain write(): the page cache
 * survives kill -9, so a killed server loses at most what it had not flushed, and no fsync
 * holds up the tick. A write error is sticky: the writer stops, and what it wrote before
 * stays readable (a reader treats the torn chunk at the end as damage and keeps the rest).
 */
#define _POSIX_C_SOURCE 200809L /* open flags, O_CLOEXEC */

#include "record_local.h"

#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/uio.h>
#include <unistd.h>

#define WR_BUF (64u << 10) /* records of one chunk */
/* The data stream's runs of plain chunks (flush_records): it must save a quarter of a
 * chunk of WR_PLAIN_MIN bytes or more. */
#define WR_PLAIN_GAIN 4u
#define WR_PLAIN_FIRST 4u
#define WR_PLAIN_MAX 64u
#define WR_PLAIN_MIN 128u
#define WR_RECORD_MAX 256  /* the largest record (an event with two full strings) */
#define WR_KEYFRAMES 3072  /* keyframes listed in the index (more are counted only) */
#define WR_CHUNK_HEAD (1 + 4 * REC_VARINT_MAX)
/* The inputs log: entries of a u64 step, a u8 count n of cranes and padding to WR_LOG_HEAD
 * bytes, then the first n crane_inputs of the step's world_inputs (the ones after them are
 * all zero bytes). 16 kB holds 186 steps of one crane, 1.5 s at 120 steps a second. */
#define WR_LOG (16u << 10)
#define WR_LOG_HEAD 16u
#define WR_LOG_ENTRY_MAX (WR_LOG_HEAD + SIM_MAX_CRANES * sizeof(crane_input))
#define WR_KF_INPUTS (1 + REC_VARINT_MAX + SIM_MAX_CRANES * (1 + SIM_MAX_AXES * 10 + 5))

typedef struct {
    uint64_t step, offset;
} wr_kf;

struct rec_writer {
    /* The per-step path's fields, the first cache line (the writer is allocated aligned):
     * log_used: bytes of the log below, the inputs not yet encoded. log_floor: no step
     * before it may be logged; at least prev_step (below), and equal to it once the log is
     * encoded. A call before it takes the slow path, which encodes the log first and so
     * decides exactly. A tick strictly between quiet_after and quiet_before carries
     * neither a hash nor a keyframe. */
    _Alignas(64) size_t log_used;
    size_t log_last; /* offset of the newest entry (log_used 0: none) */
    uint64_t log_floor;
    uint64_t now; /* the tick after_step() last saw */
    uint64_t quiet_after, quiet_before;
    int error; /* sticky REC_E* */
    /* The log itself, right after them: a step's entry is in the same pages. */
    _Alignas(64) uint8_t log[WR_LOG];

    int fd;
    char *path;
    uint64_t offset; /* bytes in the file */
    char msg[512];
    rec_zstd *z;  /* the header's JSON, keyframes */
    rec_zstd *zs; /* the data stream */
    uint32_t keyframe_steps, hash_steps;

    /* Steps. last_end: the end step of the last chunk written. prev_step: the step the next
     * record's delta is taken from (the last record's, or last_end when the buffer is
     * empty). No record may go before it. */
    uint64_t last_end, prev_step;
    uint64_t hashed_tick, keyed_tick; /* after_step() acts once per tick */
    int hashed, keyed;
    uint32_t prev_seq;
    world_inputs last;                            /* the inputs in effect: the last ones recorded */
    int32_t last_k[SIM_MAX_CRANES][SIM_MAX_AXES]; /* rec__lever_k of last's levers */
    int32_t dlast[SIM_MAX_CRANES][SIM_MAX_AXES];  /* form 3's predictor (rec__lever_step) */
    /* The chunk's previous inputs record, for REC_R_AGAIN (again_ok 0 at a chunk's start). */
    int again_ok;
    unsigned again_crane, again_mask, again_form;
    uint64_t again_gap;
    rec_texts texts; /* event texts numbered so far */

    uint8_t *rb; /* records of the chunk being built */
    size_t rb_used;
    uint8_t *zb; /* its compressed form */
    size_t zb_cap;
    size_t state_size, kf_cap, kz_cap;
    uint8_t *kf_plain, *kf_xor, *kz_plain, *kz_xor, *kf_prev;
    int have_prev;

    /* The data stream pays only where records repeat: levers read at jittered moments are
     * as random as their bits, and zstd then costs a server CPU for nothing (see
     * flush_records). plain_left: data chunks still to store plain; plain_run: the last run's
     * length, doubled each time the stream is tried again and still does not pay. */
    unsigned plain_left, plain_run;

    uint64_t n_chunks, n_inputs, n_ops, n_events, n_hashes, n_keyframes;
    wr_kf *kft;
    size_t n_kft;
};

#define WR_PRINTF(f, a) __attribute__((format(printf, f, a)))

/* The index (seven counts and the listed keyframes, each at most two 10-byte varints) is
 * built in the record buffer. */
_Static_assert((8 + 2 * WR_KEYFRAMES) * REC_VARINT_MAX <= WR_BUF, "the index fits the buffer");
_Static_assert(WR_LOG_ENTRY_MAX <= WR_LOG && SIM_MAX_CRANES <= 255, "a log entry fits the log");

static void fail(rec_writer *wr, int code, const char *fmt, ...) WR_PRINTF(3, 4);
static void fail(rec_writer *wr, int code, const char *fmt, ...)
{
    if (wr->error)
        return;
    wr->error = code;
    va_list ap;
    va_start(ap, fmt);
    int n = snprintf(wr->msg, sizeof wr->msg, "%s: ", wr->path);
    if (n >= 0 && (size_t)n < sizeof wr->msg)
        vsnprintf(wr->msg + n, sizeof wr->msg - (size_t)n, fmt, ap);
    va_end(ap);
}

/* write() until done, through EINTR and partial writes. The offset in the message is the
 * first byte that did not reach the file. */
static void write_all(rec_writer *wr, const uint8_t *p, size_t n)
{
    while (n > 0 && !wr->error) {
        ssize_t k = write(wr->fd, p, n);
        if (k < 0 && errno == EINTR)
            continue;
        if (k <= 0) {
            int e = k < 0 ? errno : EIO;
            fail(wr, REC_EIO, "write at offset %" PRIu64 ": %s", wr->offset, strerror(e));
            return;
        }
        wr->offset += (uint64_t)k;
        p += k;
        n -= (size_t)k;
    }
}

/* Compresses raw into dst when that is smaller. Returns the stored size; *z says which. */
static size_t pack(rec_writer *wr, const uint8_t *raw, size_t n, uint8_t *dst, size_t cap, int *z)
{
    size_t zn = rec__zstd_compress(wr->z, dst, cap, raw, n);
    *z = zn > 0;
    return zn > 0 ? zn : n;
}

/* writev() until done, through EINTR and partial writes (the offset in the message is the
 * first byte that did not reach the file). */
static void write_vec(rec_writer *wr, struct iovec *iov, int n)
{
    while (!wr->error) {
        while (n > 0 && iov->iov_len == 0)
            iov++, n--;
        if (n == 0)
            return;
        ssize_t k = writev(wr->fd, iov, n);
        if (k < 0 && errno == EINTR)
            continue;
        if (k <= 0) {
            int e = k < 0 ? errno : EIO;
            fail(wr, REC_EIO, "write at offset %" PRIu64 ": %s", wr->offset, strerror(e));
            return;
        }
        wr->offset += (uint64_t)k;
        size_t left = (size_t)k;
        for (; n > 0 && left >= iov->iov_len; iov++, n--)
            left -= iov->iov_len;
        if (n > 0) {
            iov->iov_base = (uint8_t *)iov->iov_base + left;
            iov->iov_len -= left;
        }
    }
}

/* One chunk: byte 0, lengths, step span, payload (stored bytes), CRC-32, in one writev(). */
static void write_chunk(rec_writer *wr, unsigned type, uint64_t start, uint64_t end,
                        const uint8_t *stored, size_t stored_len, size_t raw_len, int z)
{
    if (wr->error)
        return;
    uint64_t gap = start - wr->last_end;
    uint8_t head[WR_CHUNK_HEAD], tail[4], *p = head;
    *p++ = (uint8_t)(REC_SYNC | (gap ? REC_CHUNK_GAP : 0u) | (z ? REC_CHUNK_ZSTD : 0u) | type);
    p = rec__put_varint(p, stored_len);
    if (z)
        p = rec__put_varint(p, raw_len);
    if (gap)
        p = rec__put_varint(p, gap);
    p = rec__put_varint(p, end - start);
    uint32_t crc = rec__crc_update(0, head, (size_t)(p - head));
    rec__put_u32(tail, rec__crc_update(crc, stored, stored_len));
    struct iovec iov[3] = {
        {head, (size_t)(p - head)}, {(void *)(uintptr_t)stored, stored_len}, {tail, sizeof tail}};
    write_vec(wr, iov, 3);
    if (!wr->error) {
        wr->last_end = end;
        wr->n_chunks++;
    }
}

/* The buffered records as a data chunk ending at `end` (>= every record's step). */
static void flush_records(rec_writer *wr, uint64_t end)
{
    if (wr->error || wr->rb_used == 0)
        return;
    /* Through the data stream unless it is tiny or the stream has stopped paying: the
     * choice is made before compressing, since bytes fed to the stream are in its history
     * for good. A chunk of WR_PLAIN_MIN bytes or more that the stream shrinks by less than
     * 1/WR_PLAIN_GAIN starts a run of plain chunks of that size (4, then 8, ... up to
     * WR_PLAIN_MAX while it keeps not paying), after which one tries the stream again; one
     * that pays ends the runs. Smaller chunks cost zstd little and always go through it. At
     * the bench_net load (every lever moving, read at jittered moments, 150-350 bytes a
     * second) zstd saves 0-14 % for about 30 us a flush at level 16, the largest part of
     * the recorder's CPU; a smooth stick's records shrink 3x and stay in it. */
    int big = wr->rb_used >= WR_PLAIN_MIN;
    int z = wr->rb_used >= REC_STREAM_MIN && !(big && wr->plain_left > 0);
    if (big && wr->plain_left > 0)
        wr->plain_left--;
    size_t sn = wr->rb_used;
    if (z && !(sn = rec__zstd_stream(wr->zs, wr->zb, wr->zb_cap, wr->rb, wr->rb_used))) {
        fail(wr, REC_ENOMEM, "zstd: the data stream failed");
        return;
    }
    if (z && big && sn * WR_PLAIN_GAIN > wr->rb_used * (WR_PLAIN_GAIN - 1)) {
        wr->plain_run = wr->plain_run ? 2 * wr->plain_run : WR_PLAIN_FIRST;
        if (wr->plain_run > WR_PLAIN_MAX)
            wr->plain_run = WR_PLAIN_MAX;
        wr->plain_left = wr->plain_run;
    } else if (z && big) {
        wr->plain_run = 0;
    }
    write_chunk(wr, REC_CHUNK_DATA, wr->last_end, end, z ? wr->zb : wr->rb, sn, wr->rb_used, z);
    wr->rb_used = 0;
    wr->again_ok = 0;
    wr->prev_step = wr->last_end;
}

/* Room for one more record. A full buffer becomes a chunk that ends at the last record's
 * step (not at `now`), so a record at that step may still follow it. */
static int room(rec_writer *wr)
{
    if (wr->error)
        return 0;
    if (wr->rb_used + WR_RECORD_MAX > WR_BUF)
        flush_records(wr, wr->prev_step);
    return !wr->error;
}

static int step_ok(rec_writer *wr, uint64_t step, const char *what)
{
    if (wr->error)
        return 0;
    if (step < wr->prev_step) {
        fail(wr, REC_EINVAL,
             "%s: step %" PRIu64 " is before step %" PRIu64
             ", already recorded (records follow step order)",
             what, step, wr->prev_step);
        return 0;
    }
    return 1;
}

/* A lever in the wide form: k as int16, or the escape and the double's 8 bytes. */
static uint8_t *put_lever_wide(uint8_t *p, double v)
{
    int32_t k = rec__lever_k(v);
    if (k != REC_K_NONE)
        return rec__put_u16(p, (uint16_t)(int16_t)k);
    p = rec__put_u16(p, (uint16_t)(int16_t)REC_LEVER_ESCAPE);
    return rec__put_f64(p, v);
}

/* The inputs of one step as records: those that differ from the inputs in effect. */
static void encode_inputs(rec_writer *wr, uint64_t step, const world_inputs *in)
{
    /* Most steps change nothing (a server's inputs change at most once a tick). */
    if (memcmp(in, &wr->last, sizeof *in) == 0)
        return;
    if (!step_ok(wr, step, "rec_writer_inputs"))
        return;
    for (int c = 0; c < SIM_MAX_CRANES; c++) {
        const crane_input *ci = &in->crane[c];
        crane_input *li = &wr->last.crane[c];
        if (memcmp(ci, li, sizeof *ci) == 0)
            continue;
        unsigned mask = 0, wide = 0;
        int predicted = 1; /* every changed lever within a byte of its prediction */
        int32_t k[SIM_MAX_AXES] = {0}, kprev[SIM_MAX_AXES] = {0};
        for (int a = 0; a < SIM_MAX_AXES; a++) {
            if (rec__f64_bits(ci->lever[a]) == rec__f64_bits(li->lever[a]))
                continue;
            mask |= 1u << a;
            k[a] = rec__lever_k(ci->lever[a]);
            int32_t kp = kprev[a] = wr->last_k[c][a];
            /* One byte for a small move of a quantised lever, two for any other quantised
             * value, eleven for a double that is not k / 32767. */
            if (k[a] == REC_K_NONE || kp == REC_K_NONE || k[a] - kp < -128 || k[a] - kp > 127)
                wide |= 1u << a;
            int64_t r = k[a] == REC_K_NONE || kp == REC_K_NONE
                            ? INT64_MAX
                            : (int64_t)k[a] - kp - wr->dlast[c][a];
            if (r < -128 || r > 127)
                predicted = 0;
        }
        int sw = ci->switches != li->switches;
        if (!mask && !sw)
            continue;
        if (!room(wr))
            return;
        uint8_t *p = wr->rb + wr->rb_used;
        uint64_t gap = step - wr->prev_step;
        /* Form 3 when it applies and the step changed: a smooth stick's residuals are near 0,
         * which zstd then packs tightly; form 0 otherwise keeps a steady step in one byte. */
        unsigned form = !wide ? REC_FORM_NARROW : wide == mask ? REC_FORM_WIDE : REC_FORM_MIXED;
        if (mask && predicted)
            form = REC_FORM_PREDICTED;
        if (wr->again_ok && !sw && (unsigned)c == wr->again_crane && mask == wr->again_mask &&
            form == wr->again_form && gap == wr->again_gap) {
            *p++ = REC_R_AGAIN;
        } else {
            *p++ = (uint8_t)(REC_R_INPUTS | (unsigned)c << REC_IN_CRANE_SHIFT |
                             (sw ? REC_IN_SW : 0u) | form << REC_IN_FORM_SHIFT);
            p = rec__put_varint(p, gap);
            *p++ = (uint8_t)mask;
            if (form == REC_FORM_MIXED)
                *p++ = (uint8_t)wide;
        }
        wr->again_ok = mask && (form == REC_FORM_NARROW || form == REC_FORM_PREDICTED);
        wr->again_crane = (unsigned)c;
        wr->again_mask = mask;
        wr->again_form = form;
        wr->again_gap = gap;
        for (int a = 0; a < SIM_MAX_AXES; a++) {
            if (!(mask & (1u << a)))
                continue;
            if (form == REC_FORM_PREDICTED)
                *p++ = (uint8_t)rec__zigzag(k[a] - kprev[a] - wr->dlast[c][a]);
            else if (wide & (1u << a))
                p = put_lever_wide(p, ci->lever[a]);
            else
                *p++ = (uint8_t)rec__zigzag(k[a] - kprev[a]);
            wr->dlast[c][a] = rec__lever_step(k[a], kprev[a]);
        }
        if (sw)
            p = rec__put_varint(p, ci->switches);
        wr->rb_used = (size_t)(p - wr->rb);
        wr->prev_step = step;
        wr->n_inputs++;
        *li = *ci;
        for (int a = 0; a < SIM_MAX_AXES; a++)
            if (mask & (1u << a))
                wr->last_k[c][a] = k[a];
    }
}

/* Encodes the logged inputs, in order; the log is then empty and log_floor exact. */
static void log_drain(rec_writer *wr)
{
    world_inputs in;
    for (size_t at = 0; at < wr->log_used && !wr->error;) {
        const uint8_t *e = wr->log + at;
        uint64_t step;
        memcpy(&step, e, sizeof step);
        size_t n = e[8];
        memcpy(in.crane, e + WR_LOG_HEAD, n * sizeof in.crane[0]);
        memset(in.crane + n, 0, (SIM_MAX_CRANES - n) * sizeof in.crane[0]);
        encode_inputs(wr, step, &in);
        at += WR_LOG_HEAD + n * sizeof in.crane[0];
    }
    wr->log_used = 0;
    wr->log_floor = wr->prev_step;
}

void rec_writer_inputs(rec_writer *wr, uint64_t step, const world_inputs *in)
{
    if (!wr || !in || wr->error)
        return;
    if (step < wr->log_floor) {
        /* Perhaps before a record already written (an error), perhaps only before an
         * unchanged step's entry: encoding the log first tells which. */
        log_drain(wr);
        encode_inputs(wr, step, in);
        wr->log_floor = wr->prev_step;
        return;
    }
    /* The cranes up to the last one with a byte that is not zero (crane 0 always). */
    static const crane_input zero;
    size_t n = SIM_MAX_CRANES;
    while (n > 1 && memcmp(&in->crane[n - 1], &zero, sizeof zero) == 0)
        n--;
    /* The same inputs as the newest entry encode to nothing (they are the inputs in effect
     * by then): not logged. A server's second step of a tick is usually such a step, and
     * the entry it compares with is the one its first step wrote. */
    if (wr->log_used) {
        const uint8_t *last = wr->log + wr->log_last;
        if (last[8] == n && memcmp(last + WR_LOG_HEAD, in->crane, n * sizeof in->crane[0]) == 0)
            return;
    }
    size_t len = WR_LOG_HEAD + n * sizeof in->crane[0];
    if (wr->log_used + len > WR_LOG)
        log_drain(wr);
    uint8_t *e = wr->log + wr->log_used;
    memcpy(e, &step, sizeof step);
    e[8] = (uint8_t)n;
    for (size_t c = 0; c < n; c++) /* whole crane_inputs: a fixed-size copy each */
        memcpy(e + WR_LOG_HEAD + c * sizeof in->crane[0], &in->crane[c], sizeof in->crane[0]);
    wr->log_last = wr->log_used;
    wr->log_used += len;
    if (step > wr->log_floor)
        wr->log_floor = step;
}

void rec_writer_op(rec_writer *wr, uint64_t step, const rec_op *op)
{
    if (!wr || !op || wr->error)
        return;
    log_drain(wr);
    if (!step_ok(wr, step, "rec_writer_op"))
        return;
    if (op->kind < REC_OP_WIND || (op->kind > REC_OP_RESET && op->kind != REC_OP_LMI_DRIFT)) {
        fail(wr, REC_EINVAL, "rec_writer_op: unknown operation %d", (int)op->kind);
        return;
    }
    if (!room(wr))
        return;
    uint8_t *p = wr->rb + wr->rb_used;
    /* A wind goes out with its gust profiles as tag kind 5 (REC__OP_WIND_GUSTS); kind 1,
     * the five fields alone, is what older files hold and is still read. */
    unsigned kind = op->kind == REC_OP_WIND ? REC__OP_WIND_GUSTS : (unsigned)op->kind;
    *p++ = (uint8_t)(REC_R_OP | kind << REC_OP_SHIFT);
    p = rec__put_varint(p, step - wr->prev_step);
    switch (op->kind) {
    case REC_OP_WIND:
        p = rec__put_f64(p, op->wind.speed_mps);
        p = rec__put_f64(p, op->wind.direction_rad);
        p = rec__put_f64(p, op->wind.gust_amp_mps);
        p = rec__put_f64(p, op->wind.gust_period_s);
        p = rec__put_f64(p, op->wind.air_density);
        p = rec__put_f64(p, op->wind.turb_sigma_mps);
        p = rec__put_f64(p, op->wind.turb_length_m);
        p = rec__put_varint(p, op->wind.turb_seed);
        p = rec__put_f64(p, op->wind.gust_start_s);
        p = rec__put_f64(p, op->wind.gust_rise_s);
        p = rec__put_f64(p, op->wind.gust_peak_mps);
        p = rec__put_f64(p, op->wind.gust_duration_s);
        break;
    case REC_OP_HEAVE_COMP:
        p = rec__put_varint(p, rec__zigzag(op->mode));
        p = rec__put_f64(p, op->lag_s);
        break;
    case REC_OP_CHART:
        p = rec__put_varint(p, rec__zigzag(op->crane));
        p = rec__put_varint(p, rec__zigzag(op->chart));
        break;
    case REC_OP_RESET:
        break;
    case REC_OP_LMI_DRIFT:
        p = rec__put_varint(p, rec__zigzag(op->crane));
        p = rec__put_f64(p, op->drift_pct);
        break;
    }
    wr->rb_used = (size_t)(p - wr->rb);
    wr->prev_step = wr->log_floor = step;
    wr->n_ops++;
}

static size_t text_len(const char *s)
{
    size_t n = 0;
    while (n < REC_TEXT_LEN - 1 && s[n])
        n++;
    return n;
}

/* A text by its number when it has one, else literally (and numbered, while there is room). */
static uint8_t *put_text(uint8_t *p, rec_texts *t, const char *s)
{
    size_t n = text_len(s);
    for (int i = 0; n && i < t->n; i++)
        if (t->len[i] == n && memcmp(t->s[i], s, n) == 0)
            return rec__put_varint(p, 2u * (unsigned)i + 1u);
    p = rec__put_varint(p, 2 * n);
    memcpy(p, s, n);
    if (n && t->n < REC_TEXTS) {
        memcpy(t->s[t->n], s, n);
        t->len[t->n++] = (uint8_t)n;
    }
    return p + n;
}

void rec_writer_event(rec_writer *wr, const rec_event *ev)
{
    if (!wr || !ev || wr->error)
        return;
    log_drain(wr);
    if (!room(wr))
        return;
    /* An event may carry a tick before records already written (a server event stamped
     * earlier): it is filed at the current step with the difference, so steps never go
     * back in the file and the event keeps its own tick. */
    uint64_t step = ev->tick > wr->prev_step ? ev->tick : wr->prev_step;
    uint64_t back = step - ev->tick;
    int has_point =
        rec__f64_bits(ev->point.x) || rec__f64_bits(ev->point.y) || rec__f64_bits(ev->point.z);
    int has_value = rec__f64_bits(ev->value) != 0;
    uint8_t *p = wr->rb + wr->rb_used;
    *p++ = (uint8_t)(REC_R_EVENT | (has_point ? REC_EV_POINT : 0u) |
                     (has_value ? REC_EV_VALUE : 0u) | (back ? REC_EV_BACK : 0u));
    p = rec__put_varint(p, step - wr->prev_step);
    *p++ = ev->type;
    p = rec__put_varint(p, rec__zigzag((int64_t)ev->seq - (int64_t)wr->prev_seq));
    p = put_text(p, &wr->texts, ev->a);
    p = put_text(p, &wr->texts, ev->b);
    if (has_point) {
        p = rec__put_f64(p, ev->point.x);
        p = rec__put_f64(p, ev->point.y);
        p = rec__put_f64(p, ev->point.z);
    }
    if (has_value)
        p = rec__put_f64(p, ev->value);
    if (back)
        p = rec__put_varint(p, back);
    wr->rb_used = (size_t)(p - wr->rb);
    wr->prev_step = wr->log_floor = step;
    wr->prev_seq = ev->seq;
    wr->n_events++;
}

/* The keyframe payload: flags, the inputs in effect (cranes up to the last one that is not
 * neutral; each an axis mask of the levers that are not +0.0, those levers in the wide form,
 * the switches), then the state's bytes. Returns the length of the inputs part. */
static size_t put_kf_inputs(uint8_t *p0, unsigned flags, const world_inputs *in)
{
    int n = 0;
    for (int c = 0; c < SIM_MAX_CRANES; c++) {
        const crane_input *ci = &in->crane[c];
        int any = ci->switches != 0;
        for (int a = 0; a < SIM_MAX_AXES; a++)
            any |= rec__f64_bits(ci->lever[a]) != 0;
        if (any)
            n = c + 1;
    }
    uint8_t *p = p0;
    *p++ = (uint8_t)flags;
    p = rec__put_varint(p, (uint64_t)n);
    for (int c = 0; c < n; c++) {
        const crane_input *ci = &in->crane[c];
        unsigned mask = 0;
        for (int a = 0; a < SIM_MAX_AXES; a++)
            if (rec__f64_bits(ci->lever[a]) != 0)
                mask |= 1u << a;
        *p++ = (uint8_t)mask;
        for (int a = 0; a < SIM_MAX_AXES; a++)
            if (mask & (1u << a))
                p = put_lever_wide(p, ci->lever[a]);
        p = rec__put_varint(p, ci->switches);
    }
    return (size_t)(p - p0);
}

/* A keyframe chunk of w at step `step`: stored against the previous keyframe (XOR) when
 * that compresses better, which it does when little moved. */
static void write_keyframe(rec_writer *wr, const world *w, uint64_t step)
{
    const uint8_t *st = (const uint8_t *)world_get_state(w);
    size_t hn = put_kf_inputs(wr->kf_plain, 0, &wr->last);
    memcpy(wr->kf_plain + hn, st, wr->state_size);
    size_t n = hn + wr->state_size;
    int z, zx = 0;
    size_t sn = pack(wr, wr->kf_plain, n, wr->kz_plain, wr->kz_cap, &z), sx = SIZE_MAX;
    if (wr->have_prev) {
        put_kf_inputs(wr->kf_xor, REC_KF_XOR, &wr->last);
        for (size_t i = 0; i < wr->state_size; i++)
            wr->kf_xor[hn + i] = st[i] ^ wr->kf_prev[i];
        sx = pack(wr, wr->kf_xor, n, wr->kz_xor, wr->kz_cap, &zx);
    }
    uint64_t offset = wr->offset;
    if (sx < sn)
        write_chunk(wr, REC_CHUNK_KEYFRAME, step, step, zx ? wr->kz_xor : wr->kf_xor, sx, n, zx);
    else
        write_chunk(wr, REC_CHUNK_KEYFRAME, step, step, z ? wr->kz_plain : wr->kf_plain, sn, n, z);
    if (wr->error)
        return;
    memcpy(wr->kf_prev, st, wr->state_size);
    wr->have_prev = 1;
    wr->prev_step = step;
    if (wr->n_kft < WR_KEYFRAMES)
        wr->kft[wr->n_kft++] = (wr_kf){step, offset};
    wr->n_keyframes++;
}

/* The steps a tick t that is not a multiple of hash_steps or keyframe_steps lies between
 * (the multiples of either before and after it), as quiet_after and quiet_before. */
static void set_quiet(rec_writer *wr, uint64_t t)
{
    uint64_t h = t - t % wr->hash_steps, k = t - t % wr->keyframe_steps;
    wr->quiet_after = h > k ? h : k;
    uint64_t hn = UINT64_MAX - h < wr->hash_steps ? UINT64_MAX : h + wr->hash_steps;
    uint64_t kn = UINT64_MAX - k < wr->keyframe_steps ? UINT64_MAX : k + wr->keyframe_steps;
    wr->quiet_before = hn < kn ? hn : kn;
}

void rec_writer_after_step(rec_writer *wr, const world *w)
{
    if (!wr || !w || wr->error)
        return;
    const uint64_t t = world_get_state(w)->tick;
    if (t > wr->now)
        wr->now = t;
    if (t > wr->quiet_after && t < wr->quiet_before)
        return;
    if (t % wr->hash_steps != 0 && t % wr->keyframe_steps != 0) {
        set_quiet(wr, t);
        return;
    }
    /* A hash or a keyframe is due (t is a multiple): after the inputs logged before it. */
    log_drain(wr);
    wr->quiet_after = wr->quiet_before = 0;
    /* A tick before a record already written cannot carry a hash or a keyframe. */
    if (t < wr->prev_step)
        return;
    if (t % wr->hash_steps == 0 && !(wr->hashed && wr->hashed_tick == t) && room(wr)) {
        uint8_t *p = wr->rb + wr->rb_used;
        *p++ = REC_R_HASH;
        p = rec__put_varint(p, t - wr->prev_step);
        p = rec__put_u64(p, world_hash(w));
        wr->rb_used = (size_t)(p - wr->rb);
        wr->prev_step = t;
        wr->n_hashes++;
        wr->hashed = 1;
        wr->hashed_tick = t;
    }
    if (t % wr->keyframe_steps == 0 && !(wr->keyed && wr->keyed_tick == t)) {
        wr->keyed = 1;
        wr->keyed_tick = t;
        flush_records(wr, t);
        if (!wr->error && wr->last_end <= t)
            write_keyframe(wr, w, t);
    }
    wr->log_floor = wr->prev_step;
}

int rec_writer_flush(rec_writer *wr)
{
    if (!wr)
        return REC_EINVAL;
    log_drain(wr);
    flush_records(wr, wr->now > wr->prev_step ? wr->now : wr->prev_step);
    wr->log_floor = wr->prev_step;
    return wr->error;
}

int rec_writer_error(const rec_writer *wr, char *msg, size_t msglen)
{
    if (msg && msglen)
        snprintf(msg, msglen, "%s", wr && wr->error ? wr->msg : "");
    return wr ? wr->error : REC_EINVAL;
}

uint64_t rec_writer_bytes(const rec_writer *wr)
{
    return wr ? wr->offset : 0;
}

static void writer_free(rec_writer *wr)
{
    if (!wr)
        return;
    rec__zstd_destroy(wr->z);
    rec__zstd_destroy(wr->zs);
    free(wr->path);
    free(wr->rb);
    free(wr->zb);
    free(wr->kf_plain);
    free(wr->kf_xor);
    free(wr->kz_plain);
    free(wr->kz_xor);
    free(wr->kf_prev);
    free(wr->kft);
    free(wr);
}

/* The index: last_step, the counts, then the keyframes listed (the first WR_KEYFRAMES:
 * step and offset, each as a delta from the previous one). */
static void write_index(rec_writer *wr, uint64_t last_step)
{
    uint8_t *p = wr->rb;
    p = rec__put_varint(p, last_step);
    p = rec__put_varint(p, wr->n_chunks);
    p = rec__put_varint(p, wr->n_inputs);
    p = rec__put_varint(p, wr->n_ops);
    p = rec__put_varint(p, wr->n_events);
    p = rec__put_varint(p, wr->n_hashes);
    p = rec__put_varint(p, wr->n_keyframes);
    p = rec__put_varint(p, wr->n_kft);
    uint64_t ps = 0, po = 0;
    for (size_t i = 0; i < wr->n_kft; i++) {
        p = rec__put_varint(p, wr->kft[i].step - ps);
        p = rec__put_varint(p, wr->kft[i].offset - po);
        ps = wr->kft[i].step;
        po = wr->kft[i].offset;
    }
    size_t n = (size_t)(p - wr->rb);
    int z;
    size_t sn = pack(wr, wr->rb, n, wr->zb, wr->zb_cap, &z);
    write_chunk(wr, REC_CHUNK_INDEX, wr->last_end, wr->last_end, z ? wr->zb : wr->rb, sn, n, z);
}

int rec_writer_close(rec_writer *wr, uint64_t last_step)
{
    if (!wr)
        return 0;
    rec_writer_flush(wr);
    if (last_step < wr->last_end)
        last_step = wr->last_end;
    uint64_t index_offset = wr->offset;
    write_index(wr, last_step);
    uint8_t tr[REC_TRAILER_LEN];
    rec__put_u64(tr, index_offset);
    memcpy(tr + 8, REC_TRAILER_MAGIC, 4);
    write_all(wr, tr, sizeof tr);
    if (close(wr->fd) != 0 && !wr->error)
        fail(wr, REC_EIO, "close: %s", strerror(errno));
    int rc = wr->error;
    writer_free(wr);
    return rc;
}

static void set_err(char *err, size_t errlen, const char *fmt, ...) WR_PRINTF(3, 4);
static void set_err(char *err, size_t errlen, const char *fmt, ...)
{
    if (!err || !errlen)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, errlen, fmt, ap);
    va_end(ap);
}

static size_t str_len(const char *s, size_t cap)
{
    size_t n = 0;
    while (n < cap - 1 && s[n])
        n++;
    return n;
}

/* The header (docs/recording.md, "Header"): fixed fields, strings, seats, the scenario
 * JSON (zstd when smaller), CRC-32. Returns the malloc'd bytes and their count, or NULL. */
static uint8_t *build_header(rec_writer *wr, const rec_header *h, size_t *len)
{
    size_t jn = h->scenario_len;
    size_t zcap = rec__zstd_bound(jn);
    uint8_t *zj = malloc(zcap ? zcap : 1);
    uint8_t *b = malloc(REC_HDR_FIXED + 2 * REC_VARINT_MAX + REC_BUILD_LEN + REC_PARENT_LEN + 1 +
                        3 * REC_MAX_SEATS + 1 + 2 * REC_VARINT_MAX + jn + 4);
    if (!zj || !b) {
        free(zj);
        free(b);
        return NULL;
    }
    int z;
    size_t sn = jn ? pack(wr, (const uint8_t *)h->scenario_json, jn, zj, zcap, &z) : 0;
    if (!jn)
        z = 0;
    uint8_t *p = b;
    memcpy(p, REC_MAGIC, REC_MAGIC_LEN);
    p += REC_MAGIC_LEN;
    p = rec__put_u32(p, REC_FORMAT_VERSION);
    p += 4; /* header_len, below */
    p = rec__put_u32(p, h->protocol_version);
    p = rec__put_u32(p, (uint32_t)sizeof(world_state));
    p = rec__put_u32(p, h->session_id);
    p = rec__put_u32(p, wr->keyframe_steps);
    p = rec__put_u32(p, wr->hash_steps);
    p = rec__put_u64(p, h->start_unix_ms);
    p = rec__put_u64(p, h->parent_step);
    p = rec__put_f64(p, h->tick_hz);
    p = rec__put_f64(p, h->dt);
    size_t l = str_len(h->build_id, REC_BUILD_LEN);
    p = rec__put_varint(p, l);
    memcpy(p, h->build_id, l);
    p += l;
    l = str_len(h->parent, REC_PARENT_LEN);
    p = rec__put_varint(p, l);
    memcpy(p, h->parent, l);
    p += l;
    *p++ = (uint8_t)h->n_seats;
    for (int i = 0; i < h->n_seats; i++) {
        *p++ = h->seats[i].role;
        *p++ = (uint8_t)h->seats[i].crane;
        *p++ = h->seats[i].capacity;
    }
    *p++ = (uint8_t)(z ? 1 : 0);
    p = rec__put_varint(p, jn);
    if (z)
        p = rec__put_varint(p, sn);
    memcpy(p, z ? zj : (const uint8_t *)h->scenario_json, z ? sn : jn);
    p += z ? sn : jn;
    free(zj);
    rec__put_u32(b + 12, (uint32_t)(p - b - 16));
    p = rec__put_u32(p, rec__crc_update(0, b, (size_t)(p - b)));
    *len = (size_t)(p - b);
    return b;
}

int rec_writer_open(rec_writer **out, const char *path, const rec_header *h, const world *w,
                    const world_inputs *in, char *err, size_t errlen)
{
    set_err(err, errlen, "%s", "");
    if (out)
        *out = NULL;
    if (!out || !path || !h || !w) {
        set_err(err, errlen, "rec_writer_open: %s", rec_strerror(REC_EINVAL));
        return REC_EINVAL;
    }
    if (!h->scenario_json || h->scenario_len > REC_HEADER_MAX / 2) {
        set_err(err, errlen, "%s: the header needs the scenario JSON (at most %u bytes)", path,
                REC_HEADER_MAX / 2);
        return REC_EINVAL;
    }
    if (!(h->dt > 0 && h->dt < 1e9) || h->n_seats < 0 || h->n_seats > REC_MAX_SEATS) {
        set_err(err, errlen, "%s: the header's dt (%g) must be positive and n_seats (%d) in 0..%d",
                path, h->dt, h->n_seats, REC_MAX_SEATS);
        return REC_EINVAL;
    }
    /* Aligned, so the per-step fields share one cache line. */
    rec_writer *wr = aligned_alloc(64, (sizeof *wr + 63) / 64 * 64);
    if (wr)
        memset(wr, 0, sizeof *wr);
    if (!wr) {
        set_err(err, errlen, "%s: %s", path, rec_strerror(REC_ENOMEM));
        return REC_ENOMEM;
    }
    wr->fd = -1;
    wr->keyframe_steps = h->keyframe_steps ? h->keyframe_steps : REC_KEYFRAME_STEPS_DEFAULT;
    wr->hash_steps = h->hash_steps ? h->hash_steps : REC_HASH_STEPS_DEFAULT;
    wr->state_size = sizeof(world_state);
    wr->kf_cap = WR_KF_INPUTS + wr->state_size;
    wr->kz_cap = rec__zstd_bound(wr->kf_cap);
    wr->zb_cap = rec__zstd_bound(WR_BUF);
    size_t pl = strlen(path);
    wr->path = malloc(pl + 1);
    wr->rb = malloc(WR_BUF);
    wr->zb = malloc(wr->zb_cap);
    wr->kf_plain = malloc(wr->kf_cap);
    wr->kf_xor = malloc(wr->kf_cap);
    wr->kz_plain = malloc(wr->kz_cap);
    wr->kz_xor = malloc(wr->kz_cap);
    wr->kf_prev = malloc(wr->state_size);
    wr->kft = malloc(WR_KEYFRAMES * sizeof *wr->kft);
    wr->z = rec__zstd_compressor_create();
    wr->zs = rec__zstd_stream_compressor_create();
    if (!wr->path || !wr->rb || !wr->zb || !wr->kf_plain || !wr->kf_xor || !wr->kz_plain ||
        !wr->kz_xor || !wr->kf_prev || !wr->kft || !wr->z || !wr->zs) {
        set_err(err, errlen, "%s: %s", path, rec_strerror(REC_ENOMEM));
        writer_free(wr);
        return REC_ENOMEM;
    }
    memcpy(wr->path, path, pl + 1);
    size_t hl = 0;
    uint8_t *hb = build_header(wr, h, &hl);
    if (!hb) {
        set_err(err, errlen, "%s: %s", path, rec_strerror(REC_ENOMEM));
        writer_free(wr);
        return REC_ENOMEM;
    }
    wr->fd = open(path, O_CREAT | O_EXCL | O_WRONLY | O_CLOEXEC, 0644);
    if (wr->fd < 0) {
        set_err(err, errlen, "%s: cannot create the recording: %s", path, strerror(errno));
        free(hb);
        writer_free(wr);
        return REC_EIO;
    }
    write_all(wr, hb, hl);
    free(hb);
    if (in)
        wr->last = *in;
    for (int c = 0; c < SIM_MAX_CRANES; c++)
        for (int a = 0; a < SIM_MAX_AXES; a++)
            wr->last_k[c][a] = rec__lever_k(wr->last.crane[c].lever[a]);
    const uint64_t t = world_get_state(w)->tick;
    wr->now = wr->prev_step = t;
    wr->last_end = 0;
    write_keyframe(wr, w, t);
    wr->log_floor = wr->prev_step;
    wr->keyed = 1;
    wr->keyed_tick = t;
    if (wr->error) {
        set_err(err, errlen, "%s", wr->msg);
        close(wr->fd);
        unlink(path);
        int rc = wr->error;
        writer_free(wr);
        return rc;
    }
    *out = wr;
    return 0;
}
