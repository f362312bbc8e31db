/*
 * snapshot.c: the quantised world state (proto_state) and its snapshot message.
 *
 * proto_state_from_world() turns a world_state into integers at the precision listed in
 * protocol.h; proto_state_to_view() turns them back into SI units for a viewer. A snapshot
 * carries a proto_state as a delta against a baseline the client acknowledged, or against
 * all zeros (a full snapshot). The same code path does both, so there is one format.
 *
 * Layout (docs/protocol.md has the tables):
 *
 *   byte 0   u8  magic 0x43
 *   byte 1   u8  type 6
 *   byte 2   u8  seq: the server's count of snapshots to this client, mod 256 (stamped
 *                after encoding, proto_snapshot_stamp; the encoder writes 0)
 *   byte 3.. var tick
 *            var back: 0 for a full snapshot, else tick - baseline_tick (1..tick-1)
 *            var step_hz, in a full snapshot only (a delta inherits its baseline's)
 *   then a bit stream (LSB first), padded with zero bits to a whole byte at the end:
 *            3 bits n_cranes, 4 bits n_bodies, 5 bits n_ropes, 4 bits n_axes per crane
 *            (the *_COUNT_BITS below, each asserted to hold its SIM_MAX_* limit)
 *            global: 1 bit changed [1 bit paused, one(wind_dmps), one(wind_dir_cdeg)]
 *            per crane: 1 bit changed [grp(n_axes) q, grp(n_axes) qd, one(capacity_dpct),
 *                                      1 bit flags changed [4 bits flags]]
 *            per body:  1 bit changed [grp(3) x, grp(3) v,
 *                                      1 bit quat changed [2 bits q_big, 3 x one(q3)],
 *                                      grp(3) w]
 *            per rope:  1 bit changed [one(tension), one(length0)]
 *   one(v)  = 1 bit nonzero [svar (v - base)]
 *   grp(k)  = 1 bit changed [k x one]
 * In a delta, the "base" of a body position x and of an axis position q is not the
 * baseline's value but its prediction from the baseline's rate over the ticks between
 * (predict()): a moving load's position then costs a byte where it cost two or three.
 *
 * A field absent from the stream equals the baseline's (zero for a full snapshot). The
 * worst case (4 cranes x 8 axes, 8 bodies, 24 ropes, every value a 5-byte varint) is
 * 8564 bits = 1071 bytes (a full snapshot with a 3-byte step_hz), so every snapshot fits
 * PROTO_MAX_SNAPSHOT.
 */
#include "protocol_local.h"

#include <math.h>
#include <string.h>

#define SQRT2 1.41421356237309504880
#define Q3_SCALE (32767.0 * SQRT2)
#define WIND_DIR_MAX 18000
#define CF_ALL (PROTO_CF_WARNING | PROTO_CF_CUTOUT | PROTO_CF_HALT | PROTO_CF_NO_OPERATOR)

/* The widths of the stream's fields. A count holds 0..SIM_MAX_*: raising a limit past its
 * field fails the build here (and proto_write_bits() would refuse the value at run time)
 * instead of sending a count cut to its low bits that the decoder misreads. */
#define CRANE_COUNT_BITS 3
#define BODY_COUNT_BITS 4
#define ROPE_COUNT_BITS 5
#define AXIS_COUNT_BITS 4
#define FLAGS_BITS 4
#define Q_BIG_BITS 2
_Static_assert(SIM_MAX_CRANES < (1 << CRANE_COUNT_BITS), "n_cranes does not fit its field");
_Static_assert(SIM_MAX_BODIES < (1 << BODY_COUNT_BITS), "n_bodies does not fit its field");
_Static_assert(SIM_MAX_ROPES < (1 << ROPE_COUNT_BITS), "n_ropes does not fit its field");
_Static_assert(SIM_MAX_AXES < (1 << AXIS_COUNT_BITS), "n_axes does not fit its field");
_Static_assert(CF_ALL < (1 << FLAGS_BITS), "the crane flags do not fit their field");
_Static_assert(3 < (1 << Q_BIG_BITS), "q_big (0..3) does not fit its field");

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ---------------------------------------------------------------------------------------- */
/* Quantisation */

/* Rounds v * scale to the nearest integer, saturated to [lo, hi]; NaN gives 0. */
static int64_t quant(double v, double scale, int64_t lo, int64_t hi)
{
    double x = v * scale;
    if (!(x == x))
        return 0;
    if (x >= (double)hi)
        return hi;
    if (x <= (double)lo)
        return lo;
    int64_t q = (int64_t)llround(x);
    return q < lo ? lo : q > hi ? hi : q;
}

static int32_t q32(double v, double scale)
{
    return (int32_t)quant(v, scale, INT32_MIN, INT32_MAX);
}

/* Units per SI unit of axis a of crane c: angles in 1e-4 rad, lengths in 1 mm. */
static double axis_scale(const scenario *s, int c, int a)
{
    if (s && c < s->n_cranes && a < s->cranes[c].n_axes) {
        axis_kind k = s->cranes[c].axes[a].kind;
        if (k == AXIS_REVOLUTE || k == AXIS_ROTATOR)
            return 1e4;
    }
    return 1e3;
}

static void quat_pack(quat q, uint8_t *big, int16_t q3[3])
{
    double c[4] = {q.w, q.x, q.y, q.z};
    double n = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2] + c[3] * c[3]);
    if (!(n > 0.0) || !isfinite(n)) {
        c[0] = 1.0;
        c[1] = c[2] = c[3] = 0.0;
        n = 1.0;
    }
    int b = 0;
    for (int i = 1; i < 4; i++)
        if (fabs(c[i]) > fabs(c[b]))
            b = i;
    /* q and -q are the same rotation: make the dropped component positive. */
    double sign = c[b] < 0.0 ? -1.0 : 1.0;
    int k = 0;
    for (int i = 0; i < 4; i++)
        if (i != b)
            q3[k++] = (int16_t)quant(sign * c[i] / n, Q3_SCALE, -32767, 32767);
    *big = (uint8_t)b;
}

static quat quat_unpack(uint8_t big, const int16_t q3[3])
{
    double c[4];
    double sum = 0.0;
    int k = 0;
    for (int i = 0; i < 4; i++) {
        if (i == (int)(big & 3u))
            continue;
        c[i] = q3[k++] / Q3_SCALE;
        sum += c[i] * c[i];
    }
    c[big & 3u] = sqrt(sum < 1.0 ? 1.0 - sum : 0.0);
    double n = sqrt(sum + c[big & 3u] * c[big & 3u]);
    quat q = {c[0] / n, c[1] / n, c[2] / n, c[3] / n};
    return q;
}

void proto_state_from_world(proto_state *out, const scenario *s, const world_state *st,
                            const uint32_t *crane_flags_extra)
{
    memset(out, 0, sizeof *out);
    if (!s || !st)
        return;
    out->tick = (uint32_t)st->tick; /* wraps after 2^32 ticks (2.3 years at 60 Hz) */
    double hz = s->dt > 0 ? 1.0 / s->dt : 0.0;
    out->step_hz = (uint16_t)(hz >= 1.0 && hz <= 65535.0 ? llround(hz) : 0);
    int nc = s->n_cranes < SIM_MAX_CRANES ? s->n_cranes : SIM_MAX_CRANES;
    int nb = s->n_bodies < SIM_MAX_BODIES ? s->n_bodies : SIM_MAX_BODIES;
    int nr = s->n_ropes < SIM_MAX_ROPES ? s->n_ropes : SIM_MAX_ROPES;
    out->n_cranes = (uint8_t)(nc > 0 ? nc : 0);
    out->n_bodies = (uint8_t)(nb > 0 ? nb : 0);
    out->n_ropes = (uint8_t)(nr > 0 ? nr : 0);
    for (int c = 0; c < out->n_cranes; c++) {
        const crane_state *cs = &st->crane[c];
        proto_crane *pc = &out->crane[c];
        int na = s->cranes[c].n_axes;
        na = na < 0 ? 0 : na > SIM_MAX_AXES ? SIM_MAX_AXES : na;
        out->n_axes[c] = (uint8_t)na;
        for (int a = 0; a < na; a++) {
            double k = axis_scale(s, c, a);
            pc->q[a] = q32(cs->q[a], k);
            pc->qd[a] = q32(cs->qd[a], k);
        }
        pc->capacity_dpct = (uint16_t)quant(cs->capacity_pct, 10.0, 0, UINT16_MAX);
        uint32_t f = 0;
        if (cs->warning)
            f |= PROTO_CF_WARNING;
        if (cs->cutout)
            f |= PROTO_CF_CUTOUT;
        if (cs->switches & SIM_SW_HALT)
            f |= PROTO_CF_HALT;
        if (crane_flags_extra)
            f |= crane_flags_extra[c];
        pc->flags = (uint8_t)(f & CF_ALL);
    }
    for (int b = 0; b < out->n_bodies; b++) {
        const body_state *bs = &st->body[b];
        proto_body *pb = &out->body[b];
        const double x[3] = {bs->x.x, bs->x.y, bs->x.z}, v[3] = {bs->v.x, bs->v.y, bs->v.z},
                     w[3] = {bs->w.x, bs->w.y, bs->w.z};
        for (int i = 0; i < 3; i++) {
            pb->x[i] = q32(x[i], 1e3);
            pb->v[i] = q32(v[i], 1e3);
            pb->w[i] = q32(w[i], 1e3);
        }
        quat_pack(bs->q, &pb->q_big, pb->q3);
    }
    for (int r = 0; r < out->n_ropes; r++) {
        out->rope[r].tension = q32(st->rope[r].tension_n, 0.01);
        out->rope[r].length0 = q32(st->rope[r].length0_m, 1e3);
    }
    out->paused = st->paused ? 1 : 0;
    proto_state_set_wind(out, st->wind.speed_mps, st->wind.direction_rad);
}

void proto_state_set_wind(proto_state *out, double speed_mps, double direction_rad)
{
    out->wind_dmps = (int16_t)quant(speed_mps, 10.0, INT16_MIN, INT16_MAX);
    double dir = isfinite(direction_rad) ? remainder(direction_rad, 2.0 * M_PI) : 0.0;
    out->wind_dir_cdeg = (int16_t)quant(dir, 18000.0 / M_PI, -WIND_DIR_MAX, WIND_DIR_MAX);
}

void proto_state_to_view(const proto_state *st, const scenario *s, proto_view *out)
{
    memset(out, 0, sizeof *out);
    if (!st)
        return;
    out->tick = st->tick;
    out->n_cranes = st->n_cranes <= SIM_MAX_CRANES ? st->n_cranes : SIM_MAX_CRANES;
    out->n_bodies = st->n_bodies <= SIM_MAX_BODIES ? st->n_bodies : SIM_MAX_BODIES;
    out->n_ropes = st->n_ropes <= SIM_MAX_ROPES ? st->n_ropes : SIM_MAX_ROPES;
    for (int c = 0; c < out->n_cranes; c++) {
        int na = st->n_axes[c] <= SIM_MAX_AXES ? st->n_axes[c] : SIM_MAX_AXES;
        for (int a = 0; a < na; a++) {
            double k = axis_scale(s, c, a);
            out->q[c][a] = st->crane[c].q[a] / k;
            out->qd[c][a] = st->crane[c].qd[a] / k;
        }
        out->capacity_pct[c] = st->crane[c].capacity_dpct / 10.0;
        out->crane_flags[c] = st->crane[c].flags;
    }
    for (int b = 0; b < out->n_bodies; b++) {
        const proto_body *pb = &st->body[b];
        out->x[b] = v3(pb->x[0] / 1e3, pb->x[1] / 1e3, pb->x[2] / 1e3);
        out->v[b] = v3(pb->v[0] / 1e3, pb->v[1] / 1e3, pb->v[2] / 1e3);
        out->w[b] = v3(pb->w[0] / 1e3, pb->w[1] / 1e3, pb->w[2] / 1e3);
        out->q_body[b] = quat_unpack(pb->q_big, pb->q3);
    }
    for (int r = 0; r < out->n_ropes; r++) {
        out->tension_n[r] = st->rope[r].tension * 100.0;
        out->length0_m[r] = st->rope[r].length0 / 1e3;
    }
    out->paused = st->paused;
    out->wind_mps = st->wind_dmps / 10.0;
    out->wind_dir_rad = st->wind_dir_cdeg / 100.0 * SIM_DEG;
}

/* ---------------------------------------------------------------------------------------- */
/* Prediction */

/* Deltas longer than this (about 9 minutes at 120 Hz) predict nothing: the product below
 * stays far inside int64. */
#define PREDICT_MAX_BACK 65535u

/* The position a baseline value `x` moving at `rate` (units per second) reaches `back`
 * ticks later, at `step_hz` ticks per second: x + rate * back / step_hz, the quotient
 * rounded half away from zero, the sum saturated to int32. Integer arithmetic only, so
 * every implementation predicts exactly the same value (docs/protocol.md 6.1). Without a
 * rate of ticks (0) or for a very old baseline the prediction is x itself. */
static int32_t predict(int32_t x, int32_t rate, uint32_t back, uint16_t step_hz)
{
    if (step_hz == 0 || back > PREDICT_MAX_BACK)
        return x;
    int64_t num = (int64_t)rate * (int64_t)back, d = step_hz;
    int64_t q = num >= 0 ? (num + d / 2) / d : -((-num + d / 2) / d);
    int64_t p = (int64_t)x + q;
    return (int32_t)(p < INT32_MIN ? INT32_MIN : p > INT32_MAX ? INT32_MAX : p);
}

/* The predictions of n positions from the baseline's positions and rates. */
static void predict_n(int32_t *out, const int32_t *x, const int32_t *rate, int n, uint32_t back,
                      uint16_t step_hz)
{
    for (int i = 0; i < n; i++)
        out[i] = predict(x[i], rate[i], back, step_hz);
}

/* ---------------------------------------------------------------------------------------- */
/* Snapshot encoding */

static int state_ok(const proto_state *st)
{
    if (st->n_cranes > SIM_MAX_CRANES || st->n_bodies > SIM_MAX_BODIES ||
        st->n_ropes > SIM_MAX_ROPES || st->paused > 1 || st->wind_dir_cdeg < -WIND_DIR_MAX ||
        st->wind_dir_cdeg > WIND_DIR_MAX)
        return 0;
    for (int c = 0; c < st->n_cranes; c++)
        if (st->n_axes[c] > SIM_MAX_AXES || (st->crane[c].flags & ~CF_ALL))
            return 0;
    for (int b = 0; b < st->n_bodies; b++) {
        if (st->body[b].q_big > 3)
            return 0;
        for (int i = 0; i < 3; i++)
            if (st->body[b].q3[i] < -32767)
                return 0;
    }
    return 1;
}

static int same_counts(const proto_state *a, const proto_state *b)
{
    if (a->n_cranes != b->n_cranes || a->n_bodies != b->n_bodies || a->n_ropes != b->n_ropes)
        return 0;
    for (int c = 0; c < a->n_cranes; c++)
        if (a->n_axes[c] != b->n_axes[c])
            return 0;
    return 1;
}

static void put_one(proto_writer *w, int64_t cur, int64_t base)
{
    proto_write_bits(w, cur != base, 1);
    if (cur != base)
        proto_write_svarint(w, cur - base);
}

static int differ32(const int32_t *a, const int32_t *b, int n)
{
    for (int i = 0; i < n; i++)
        if (a[i] != b[i])
            return 1;
    return 0;
}

static void put_grp32(proto_writer *w, const int32_t *cur, const int32_t *base, int n)
{
    int ch = differ32(cur, base, n);
    proto_write_bits(w, (uint32_t)ch, 1);
    if (ch)
        for (int i = 0; i < n; i++)
            put_one(w, cur[i], base[i]);
}

/* `pq`: the predicted axis positions. */
static int crane_differs(const proto_crane *a, const proto_crane *b, const int32_t *pq, int na)
{
    return differ32(a->q, pq, na) || differ32(a->qd, b->qd, na) ||
           a->capacity_dpct != b->capacity_dpct || a->flags != b->flags;
}

static int quat_differs(const proto_body *a, const proto_body *b)
{
    return a->q_big != b->q_big || a->q3[0] != b->q3[0] || a->q3[1] != b->q3[1] ||
           a->q3[2] != b->q3[2];
}

/* `px`: the predicted position. */
static int body_differs(const proto_body *a, const proto_body *b, const int32_t *px)
{
    return differ32(a->x, px, 3) || differ32(a->v, b->v, 3) || differ32(a->w, b->w, 3) ||
           quat_differs(a, b);
}

int proto_encode_snapshot(uint8_t *buf, size_t cap, const proto_state *cur, const proto_state *base)
{
    if (!buf || !cur || !state_ok(cur))
        return PROTO_EINVAL;
    proto_state zero;
    int full = !base || base->tick == 0;
    if (full) {
        memset(&zero, 0, sizeof zero);
        base = &zero;
    } else {
        if (!state_ok(base) || base->tick >= cur->tick)
            return PROTO_EINVAL;
        if (!same_counts(cur, base))
            return PROTO_EBASELINE;
    }

    proto_writer w;
    proto_writer_init(&w, buf, cap < PROTO_MAX_SNAPSHOT ? cap : PROTO_MAX_SNAPSHOT);
    proto__write_header(&w, MSG_SNAPSHOT);
    proto_write_bits(&w, 0, 8); /* seq: stamped by the server (proto_snapshot_stamp) */
    proto_write_varint(&w, cur->tick);
    uint32_t back = full ? 0u : cur->tick - base->tick;
    proto_write_varint(&w, back);
    if (full)
        proto_write_varint(&w, cur->step_hz);
    /* The rate of ticks of a delta is its baseline's: the decoder knows no other. */
    uint16_t step_hz = full ? 0 : base->step_hz;
    proto_write_bits(&w, cur->n_cranes, CRANE_COUNT_BITS);
    proto_write_bits(&w, cur->n_bodies, BODY_COUNT_BITS);
    proto_write_bits(&w, cur->n_ropes, ROPE_COUNT_BITS);
    for (int c = 0; c < cur->n_cranes; c++)
        proto_write_bits(&w, cur->n_axes[c], AXIS_COUNT_BITS);

    int g = cur->paused != base->paused || cur->wind_dmps != base->wind_dmps ||
            cur->wind_dir_cdeg != base->wind_dir_cdeg;
    proto_write_bits(&w, (uint32_t)g, 1);
    if (g) {
        proto_write_bits(&w, cur->paused, 1);
        put_one(&w, cur->wind_dmps, base->wind_dmps);
        put_one(&w, cur->wind_dir_cdeg, base->wind_dir_cdeg);
    }
    for (int c = 0; c < cur->n_cranes; c++) {
        const proto_crane *a = &cur->crane[c], *b = &base->crane[c];
        int na = cur->n_axes[c];
        int32_t pq[SIM_MAX_AXES];
        predict_n(pq, b->q, b->qd, na, back, step_hz);
        int ch = crane_differs(a, b, pq, na);
        proto_write_bits(&w, (uint32_t)ch, 1);
        if (!ch)
            continue;
        put_grp32(&w, a->q, pq, na);
        put_grp32(&w, a->qd, b->qd, na);
        put_one(&w, a->capacity_dpct, b->capacity_dpct);
        proto_write_bits(&w, a->flags != b->flags, 1);
        if (a->flags != b->flags)
            proto_write_bits(&w, a->flags, FLAGS_BITS);
    }
    for (int i = 0; i < cur->n_bodies; i++) {
        const proto_body *a = &cur->body[i], *b = &base->body[i];
        int32_t px[3];
        predict_n(px, b->x, b->v, 3, back, step_hz);
        int ch = body_differs(a, b, px);
        proto_write_bits(&w, (uint32_t)ch, 1);
        if (!ch)
            continue;
        put_grp32(&w, a->x, px, 3);
        put_grp32(&w, a->v, b->v, 3);
        int qc = quat_differs(a, b);
        proto_write_bits(&w, (uint32_t)qc, 1);
        if (qc) {
            proto_write_bits(&w, a->q_big, Q_BIG_BITS);
            for (int k = 0; k < 3; k++)
                put_one(&w, a->q3[k], b->q3[k]);
        }
        put_grp32(&w, a->w, b->w, 3);
    }
    for (int r = 0; r < cur->n_ropes; r++) {
        const proto_rope *a = &cur->rope[r], *b = &base->rope[r];
        int ch = a->tension != b->tension || a->length0 != b->length0;
        proto_write_bits(&w, (uint32_t)ch, 1);
        if (!ch)
            continue;
        put_one(&w, a->tension, b->tension);
        put_one(&w, a->length0, b->length0);
    }
    return proto__writer_result(&w);
}

/* ---------------------------------------------------------------------------------------- */
/* Snapshot decoding */

/* Reads the header up to and including `back`; fills tick and baseline tick. */
static int read_snapshot_head(proto_reader *r, const uint8_t *buf, size_t len, uint8_t *seq,
                              uint32_t *tick, uint32_t *baseline, uint16_t *step_hz)
{
    int rc = proto__read_header(r, buf, len, MSG_SNAPSHOT);
    if (rc)
        return rc;
    *seq = proto__read_u8(r);
    *tick = proto__read_varint_max(r, UINT32_MAX);
    uint32_t back = proto__read_varint_max(r, UINT32_MAX);
    if (r->error)
        return r->error;
    /* A baseline is an earlier tick, never tick 0 (which would read as "full"). */
    if (back != 0 && back >= *tick)
        return PROTO_ERANGE;
    *baseline = back ? *tick - back : 0;
    *step_hz = 0;
    if (back == 0) {
        *step_hz = (uint16_t)proto__read_varint_max(r, UINT16_MAX);
        if (r->error)
            return r->error;
    }
    return 0;
}

int proto_snapshot_peek(const uint8_t *buf, size_t len, uint8_t *seq, uint32_t *baseline_tick)
{
    proto_reader r;
    uint32_t tick, bt;
    uint16_t hz;
    uint8_t sq;
    int rc = read_snapshot_head(&r, buf, len, &sq, &tick, &bt, &hz);
    if (rc)
        return rc;
    if (seq)
        *seq = sq;
    if (baseline_tick)
        *baseline_tick = bt;
    return 0;
}

int proto_snapshot_baseline(const uint8_t *buf, size_t len, uint32_t *baseline_tick)
{
    if (!baseline_tick)
        return PROTO_EINVAL;
    return proto_snapshot_peek(buf, len, NULL, baseline_tick);
}

void proto_snapshot_stamp(uint8_t *buf, size_t len, uint8_t seq)
{
    if (buf && len > PROTO_SNAPSHOT_SEQ_OFFSET)
        buf[PROTO_SNAPSHOT_SEQ_OFFSET] = seq;
}

/* Reads one(v): base, or base + a delta that must land in [lo, hi]. */
static int64_t get_one(proto_reader *r, int64_t base, int64_t lo, int64_t hi)
{
    if (!proto_read_bits(r, 1))
        return base;
    int64_t d = proto_read_svarint(r);
    if (r->error)
        return base;
    if (d == 0 || d < lo - base || d > hi - base) {
        proto__reader_fail(r, PROTO_ERANGE); /* a set bit promises a nonzero delta */
        return base;
    }
    return base + d;
}

static void get_grp32(proto_reader *r, int32_t *out, const int32_t *base, int n)
{
    int ch = (int)proto_read_bits(r, 1);
    for (int i = 0; i < n; i++)
        out[i] = ch ? (int32_t)get_one(r, base[i], INT32_MIN, INT32_MAX) : base[i];
}

int proto_decode_snapshot(const uint8_t *buf, size_t len, const proto_state *base,
                          msg_snapshot *out)
{
    proto_reader r;
    uint32_t tick, bt;
    uint16_t full_hz;
    uint8_t seq;
    if (!out)
        return PROTO_EINVAL;
    int rc = read_snapshot_head(&r, buf, len, &seq, &tick, &bt, &full_hz);
    if (rc)
        return rc;
    if (bt != 0 && (!base || base->tick != bt))
        return PROTO_EBASELINE;

    /* Built in a local so that `out` may hold `base`. */
    proto_state st, zero;
    memset(&st, 0, sizeof st);
    const proto_state *b0 = base;
    if (bt == 0) {
        memset(&zero, 0, sizeof zero);
        b0 = &zero;
    }
    st.tick = tick;
    st.step_hz = bt == 0 ? full_hz : b0->step_hz;
    const uint32_t back = bt == 0 ? 0u : tick - bt;
    const uint16_t step_hz = bt == 0 ? 0 : b0->step_hz; /* as the encoder: see there */
    st.n_cranes = (uint8_t)proto_read_bits(&r, CRANE_COUNT_BITS);
    st.n_bodies = (uint8_t)proto_read_bits(&r, BODY_COUNT_BITS);
    st.n_ropes = (uint8_t)proto_read_bits(&r, ROPE_COUNT_BITS);
    if (r.error)
        return r.error;
    if (st.n_cranes > SIM_MAX_CRANES || st.n_bodies > SIM_MAX_BODIES || st.n_ropes > SIM_MAX_ROPES)
        return PROTO_ERANGE;
    for (int c = 0; c < st.n_cranes; c++) {
        st.n_axes[c] = (uint8_t)proto_read_bits(&r, AXIS_COUNT_BITS);
        if (!r.error && st.n_axes[c] > SIM_MAX_AXES)
            return PROTO_ERANGE;
    }
    if (r.error)
        return r.error;
    if (bt != 0 && !same_counts(&st, b0))
        return PROTO_EBASELINE;

    st.paused = b0->paused;
    st.wind_dmps = b0->wind_dmps;
    st.wind_dir_cdeg = b0->wind_dir_cdeg;
    if (proto_read_bits(&r, 1)) {
        st.paused = (uint8_t)proto_read_bits(&r, 1);
        st.wind_dmps = (int16_t)get_one(&r, b0->wind_dmps, INT16_MIN, INT16_MAX);
        st.wind_dir_cdeg = (int16_t)get_one(&r, b0->wind_dir_cdeg, -WIND_DIR_MAX, WIND_DIR_MAX);
    }
    for (int c = 0; c < st.n_cranes && !r.error; c++) {
        proto_crane *a = &st.crane[c];
        const proto_crane *b = &b0->crane[c];
        int na = st.n_axes[c];
        *a = *b;
        /* Values past n_axes are not part of the state. */
        for (int i = na; i < SIM_MAX_AXES; i++)
            a->q[i] = a->qd[i] = 0;
        int32_t pq[SIM_MAX_AXES];
        predict_n(pq, b->q, b->qd, na, back, step_hz);
        /* A crane without the changed bit is exactly its prediction. */
        memcpy(a->q, pq, (size_t)na * sizeof pq[0]);
        if (!proto_read_bits(&r, 1))
            continue;
        get_grp32(&r, a->q, pq, na);
        get_grp32(&r, a->qd, b->qd, na);
        a->capacity_dpct = (uint16_t)get_one(&r, b->capacity_dpct, 0, UINT16_MAX);
        if (proto_read_bits(&r, 1))
            a->flags = (uint8_t)proto_read_bits(&r, FLAGS_BITS);
    }
    for (int i = 0; i < st.n_bodies && !r.error; i++) {
        proto_body *a = &st.body[i];
        const proto_body *b = &b0->body[i];
        *a = *b;
        int32_t px[3];
        predict_n(px, b->x, b->v, 3, back, step_hz);
        memcpy(a->x, px, sizeof px);
        if (!proto_read_bits(&r, 1))
            continue;
        get_grp32(&r, a->x, px, 3);
        get_grp32(&r, a->v, b->v, 3);
        if (proto_read_bits(&r, 1)) {
            a->q_big = (uint8_t)proto_read_bits(&r, Q_BIG_BITS);
            for (int k = 0; k < 3; k++)
                a->q3[k] = (int16_t)get_one(&r, b->q3[k], -32767, 32767);
        }
        get_grp32(&r, a->w, b->w, 3);
    }
    for (int i = 0; i < st.n_ropes && !r.error; i++) {
        proto_rope *a = &st.rope[i];
        const proto_rope *b = &b0->rope[i];
        *a = *b;
        if (!proto_read_bits(&r, 1))
            continue;
        a->tension = (int32_t)get_one(&r, b->tension, INT32_MIN, INT32_MAX);
        a->length0 = (int32_t)get_one(&r, b->length0, INT32_MIN, INT32_MAX);
    }
    rc = proto_reader_finish(&r);
    if (rc)
        return rc;
    if (!state_ok(&st)) /* a baseline given by the caller may itself be out of range */
        return PROTO_ERANGE;
    out->seq = seq;
    out->tick = tick;
    out->baseline_tick = bt;
    out->state = st;
    return 0;
}
