/*
 * fuzz_protocol.c: libFuzzer target for every decoder of protocol/. Any byte string goes to
 * proto_peek_type(), every proto_decode_*() (the cookie datagrams' too, and the reader of
 * ENet's CONNECT) and the snapshot decoder with and without a fixed baseline. A decoder must return 0 or a negative PROTO_E* code and never read
 * outside the input (ASan watches a copy of exactly `size` bytes). Whatever decodes is
 * encoded again and decoded again, and the two decoded messages must be equal: the
 * encoders accept everything the decoders accept, and nothing is lost on the way.
 *
 * The baseline (tick 100, one crane of three axes, two bodies, two ropes) is the one the
 * delta seeds in tests/fuzz/corpus/protocol/ were encoded against.
 */
#include "protocol.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define OUT_CAP (PROTO_MAX_WELCOME + 64)

static void check(int cond)
{
    if (!cond)
        abort();
}

static void check_rc(int rc)
{
    check(rc <= 0 && rc >= PROTO_EINVAL);
}

static void fuzz_baseline(proto_state *st)
{
    memset(st, 0, sizeof *st);
    st->tick = 100;
    st->step_hz = 120; /* deltas against it predict positions from these rates */
    st->n_cranes = 1;
    st->n_axes[0] = 3;
    st->crane[0].q[0] = -15708;
    st->crane[0].q[1] = 20000;
    st->crane[0].q[2] = 30500;
    st->crane[0].qd[0] = 120;
    st->crane[0].capacity_dpct = 553;
    st->crane[0].flags = PROTO_CF_WARNING;
    st->n_bodies = 2;
    st->body[0].x[0] = 20000;
    st->body[0].x[2] = 5500;
    st->body[1].x[0] = 20000;
    st->body[1].x[2] = 1600;
    st->body[1].q3[2] = 1234;
    st->body[1].w[2] = -17;
    st->body[0].v[0] = 1500; /* moving, so that a delta's positions are predicted */
    st->body[0].v[2] = -40000;
    st->n_ropes = 2;
    st->rope[0].tension = 4460;
    st->rope[0].length0 = 24500;
    st->rope[1].tension = 1100;
    st->rope[1].length0 = 3000;
    st->wind_dmps = 52;
    st->wind_dir_cdeg = -9000;
}

static int states_equal(const proto_state *a, const proto_state *b)
{
    if (a->tick != b->tick || a->step_hz != b->step_hz || a->n_cranes != b->n_cranes ||
        a->n_bodies != b->n_bodies || a->n_ropes != b->n_ropes || a->paused != b->paused ||
        a->wind_dmps != b->wind_dmps || a->wind_dir_cdeg != b->wind_dir_cdeg)
        return 0;
    for (int c = 0; c < a->n_cranes; c++) {
        if (a->n_axes[c] != b->n_axes[c] ||
            a->crane[c].capacity_dpct != b->crane[c].capacity_dpct ||
            a->crane[c].flags != b->crane[c].flags)
            return 0;
        for (int i = 0; i < a->n_axes[c]; i++)
            if (a->crane[c].q[i] != b->crane[c].q[i] || a->crane[c].qd[i] != b->crane[c].qd[i])
                return 0;
    }
    for (int i = 0; i < a->n_bodies; i++) {
        const proto_body *p = &a->body[i], *q = &b->body[i];
        if (p->q_big != q->q_big)
            return 0;
        for (int k = 0; k < 3; k++)
            if (p->x[k] != q->x[k] || p->v[k] != q->v[k] || p->w[k] != q->w[k] ||
                p->q3[k] != q->q3[k])
                return 0;
    }
    for (int r = 0; r < a->n_ropes; r++)
        if (a->rope[r].tension != b->rope[r].tension || a->rope[r].length0 != b->rope[r].length0)
            return 0;
    return 1;
}

/* Everything below is one message type each: decode, and on success re-encode into `out`
 * and decode again. Decoders zero their whole output first, so memcmp is exact for the
 * messages without pointers. */
static void fuzz_messages(const uint8_t *d, size_t n, uint8_t *out)
{
    int rc, len;
    {
        msg_hello a, b;
        rc = proto_decode_hello(d, n, &a);
        check_rc(rc);
        if (rc == 0) {
            len = proto_encode_hello(out, OUT_CAP, &a);
            check(len > 0 && proto_decode_hello(out, (size_t)len, &b) == 0);
            check(memcmp(&a, &b, sizeof a) == 0);
        }
    }
    {
        msg_welcome a, b;
        rc = proto_decode_welcome(d, n, &a);
        check_rc(rc);
        if (rc == 0) {
            check(a.scenario_len == 0 || ((const uint8_t *)a.scenario >= d &&
                                          (const uint8_t *)a.scenario + a.scenario_len <= d + n));
            len = proto_encode_welcome(out, OUT_CAP, &a);
            check(len > 0 && proto_decode_welcome(out, (size_t)len, &b) == 0);
            check(a.client_id == b.client_id && a.role == b.role && a.crane == b.crane &&
                  a.session_id == b.session_id && a.tick_hz == b.tick_hz &&
                  a.snapshot_hz == b.snapshot_hz && memcmp(&a.dt, &b.dt, sizeof a.dt) == 0 &&
                  a.tick == b.tick && a.scenario_len == b.scenario_len &&
                  memcmp(a.scenario, b.scenario, a.scenario_len) == 0);
        }
    }
    {
        msg_reject a, b;
        rc = proto_decode_reject(d, n, &a);
        check_rc(rc);
        if (rc == 0) {
            len = proto_encode_reject(out, OUT_CAP, &a);
            check(len > 0 && proto_decode_reject(out, (size_t)len, &b) == 0);
            check(memcmp(&a, &b, sizeof a) == 0);
        }
    }
    {
        msg_input a, b;
        rc = proto_decode_input(d, n, &a);
        check_rc(rc);
        if (rc == 0) {
            len = proto_encode_input(out, OUT_CAP, &a);
            check(len > 0 && len <= PROTO_MAX_CLIENT_MSG);
            check(proto_decode_input(out, (size_t)len, &b) == 0);
            check(memcmp(&a, &b, sizeof a) == 0);
        }
    }
    {
        msg_ack a, b;
        rc = proto_decode_ack(d, n, &a);
        check_rc(rc);
        if (rc == 0) {
            len = proto_encode_ack(out, OUT_CAP, &a);
            check(len > 0 && proto_decode_ack(out, (size_t)len, &b) == 0);
            check(memcmp(&a, &b, sizeof a) == 0);
        }
    }
    {
        msg_event a, b;
        rc = proto_decode_event(d, n, &a);
        check_rc(rc);
        if (rc == 0) {
            len = proto_encode_event(out, OUT_CAP, &a);
            check(len > 0 && proto_decode_event(out, (size_t)len, &b) == 0);
            check(memcmp(&a, &b, sizeof a) == 0);
        }
    }
    {
        msg_signal a, b;
        rc = proto_decode_signal(d, n, &a);
        check_rc(rc);
        if (rc == 0) {
            len = proto_encode_signal(out, OUT_CAP, &a);
            check(len > 0 && proto_decode_signal(out, (size_t)len, &b) == 0);
            check(memcmp(&a, &b, sizeof a) == 0);
        }
    }
    {
        msg_instructor a, b;
        rc = proto_decode_instructor(d, n, &a);
        check_rc(rc);
        if (rc == 0) {
            len = proto_encode_instructor(out, OUT_CAP, &a);
            check(len > 0 && proto_decode_instructor(out, (size_t)len, &b) == 0);
            check(memcmp(&a, &b, sizeof a) == 0);
        }
    }
    {
        rc = proto_decode_list_request(d, n);
        check_rc(rc);
        if (rc == 0) {
            len = proto_encode_list_request(out, OUT_CAP);
            check(len == 2 && proto_decode_list_request(out, (size_t)len) == 0);
        }
    }
    {
        static msg_session_list a, b; /* large; the target is single-threaded */
        rc = proto_decode_session_list(d, n, &a);
        check_rc(rc);
        if (rc == 0) {
            len = proto_encode_session_list(out, OUT_CAP, &a);
            check(len > 0 && proto_decode_session_list(out, (size_t)len, &b) == 0);
            check(memcmp(&a, &b, sizeof a) == 0);
        }
    }
    {
        msg_roster a, b;
        rc = proto_decode_roster(d, n, &a);
        check_rc(rc);
        if (rc == 0) {
            len = proto_encode_roster(out, OUT_CAP, &a);
            check(len > 0 && proto_decode_roster(out, (size_t)len, &b) == 0);
            check(memcmp(&a, &b, sizeof a) == 0);
        }
    }
    {
        msg_replay_status a, b;
        rc = proto_decode_replay_status(d, n, &a);
        check_rc(rc);
        if (rc == 0) {
            len = proto_encode_replay_status(out, OUT_CAP, &a);
            check(len > 0 && proto_decode_replay_status(out, (size_t)len, &b) == 0);
            check(memcmp(&a, &b, sizeof a) == 0);
        }
    }
    {
        static msg_replay_marks a, b;
        rc = proto_decode_replay_marks(d, n, &a);
        check_rc(rc);
        if (rc == 0) {
            len = proto_encode_replay_marks(out, OUT_CAP, &a);
            check(len > 0 && proto_decode_replay_marks(out, (size_t)len, &b) == 0);
            check(memcmp(&a, &b, sizeof a) == 0);
        }
    }
    {
        static msg_replay_deductions a, b;
        rc = proto_decode_replay_deductions(d, n, &a);
        check_rc(rc);
        if (rc == 0) {
            len = proto_encode_replay_deductions(out, OUT_CAP, &a);
            check(len > 0 && proto_decode_replay_deductions(out, (size_t)len, &b) == 0);
            check(memcmp(&a, &b, sizeof a) == 0);
        }
    }
    {
        static msg_recording_list a, b;
        rc = proto_decode_recording_list(d, n, &a);
        check_rc(rc);
        if (rc == 0) {
            len = proto_encode_recording_list(out, OUT_CAP, &a);
            check(len > 0 && proto_decode_recording_list(out, (size_t)len, &b) == 0);
            check(memcmp(&a, &b, sizeof a) == 0);
        }
    }
    {
        static msg_scenario_list a, b;
        rc = proto_decode_scenario_list(d, n, &a);
        check_rc(rc);
        if (rc == 0) {
            len = proto_encode_scenario_list(out, OUT_CAP, &a);
            check(len > 0 && proto_decode_scenario_list(out, (size_t)len, &b) == 0);
            check(memcmp(&a, &b, sizeof a) == 0);
        }
    }
    {
        static msg_session_info a, b;
        rc = proto_decode_session_info(d, n, &a);
        check_rc(rc);
        if (rc == 0) {
            len = proto_encode_session_info(out, OUT_CAP, &a);
            check(len > 0 && proto_decode_session_info(out, (size_t)len, &b) == 0);
            check(memcmp(&a, &b, sizeof a) == 0);
        }
    }
    {
        msg_catch_up a, b;
        rc = proto_decode_catch_up(d, n, &a);
        check_rc(rc);
        if (rc == 0) {
            len = proto_encode_catch_up(out, OUT_CAP, &a);
            check(len > 0 && proto_decode_catch_up(out, (size_t)len, &b) == 0);
            check(memcmp(&a, &b, sizeof a) == 0);
        }
    }
}

static void fuzz_snapshots(const uint8_t *d, size_t n, uint8_t *out)
{
    proto_state base;
    msg_snapshot a, b;
    uint32_t bt = 0;
    fuzz_baseline(&base);
    int rc = proto_snapshot_baseline(d, n, &bt);
    check_rc(rc);
    uint8_t seq = 0;
    int rs = proto_snapshot_peek(d, n, &seq, NULL);
    check_rc(rs);
    check((rs == 0) == (rc == 0)); /* the same header, read by both */

    rc = proto_decode_snapshot(d, n, NULL, &a);
    check_rc(rc);
    if (rc == 0) {
        check(a.baseline_tick == 0 && a.tick == a.state.tick);
        check(rs == 0 && a.seq == seq);
        /* The server's stamp changes the sequence byte and nothing else. */
        int len0 = proto_encode_snapshot(out, PROTO_MAX_SNAPSHOT, &a.state, NULL);
        check(len0 > 0);
        proto_snapshot_stamp(out, (size_t)len0, (uint8_t)(seq + 1));
        check(proto_decode_snapshot(out, (size_t)len0, NULL, &b) == 0);
        check(b.seq == (uint8_t)(seq + 1) && states_equal(&a.state, &b.state));
        int len = proto_encode_snapshot(out, PROTO_MAX_SNAPSHOT, &a.state, NULL);
        check(len > 0 && len <= PROTO_MAX_SNAPSHOT);
        check(proto_decode_snapshot(out, (size_t)len, NULL, &b) == 0);
        check(states_equal(&a.state, &b.state));
    }

    rc = proto_decode_snapshot(d, n, &base, &a);
    check_rc(rc);
    if (rc == 0) {
        check(a.baseline_tick == 0 || (a.baseline_tick == base.tick && bt == base.tick));
        /* Against the baseline when it is a delta, and as a full snapshot always. */
        const proto_state *against = a.baseline_tick ? &base : NULL;
        int len = proto_encode_snapshot(out, PROTO_MAX_SNAPSHOT, &a.state, against);
        check(len > 0 && len <= PROTO_MAX_SNAPSHOT);
        check(proto_decode_snapshot(out, (size_t)len, &base, &b) == 0);
        check(states_equal(&a.state, &b.state));
        len = proto_encode_snapshot(out, PROTO_MAX_SNAPSHOT, &a.state, NULL);
        check(len > 0 && proto_decode_snapshot(out, (size_t)len, NULL, &b) == 0);
        check(states_equal(&a.state, &b.state));
        /* A view of any decoded state is finite. */
        proto_view v;
        proto_state_to_view(&a.state, NULL, &v);
        for (int i = 0; i < v.n_bodies; i++)
            check(v.q_body[i].w == v.q_body[i].w && v.q_body[i].x == v.q_body[i].x);
    }
}

/* The datagrams of the cookie handshake and the CONNECT reader (cookie.c): what decodes
 * re-encodes to the same bytes; the CONNECT reader says 1 only for a lone 48-byte command. */
static void fuzz_cookie(const uint8_t *d, size_t size, uint8_t *out)
{
    int rc = proto_decode_cookie_request(d, size);
    check_rc(rc);
    if (rc == 0) {
        check(proto_encode_cookie_request(out, OUT_CAP) == (int)size);
        check(memcmp(out, d, size) == 0);
    }
    uint32_t cookie = 0;
    rc = proto_decode_cookie_reply(d, size, &cookie);
    check_rc(rc);
    if (rc == 0) {
        check(proto_encode_cookie_reply(out, OUT_CAP, cookie) == (int)size);
        check(memcmp(out, d, size) == 0);
    }
    proto_enet_connect_info c;
    rc = proto_enet_connect(d, size, &c);
    check(rc == 1 || (rc <= 0 && rc >= PROTO_EINVAL));
    if (rc == 1)
        check(size == 50 || size == 52);
    (void)proto_is_cookie_datagram(d, size);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static uint8_t *out;
    if (!out) {
        out = malloc(OUT_CAP);
        check(out != NULL);
    }
    /* An exact-size copy, so a read one byte past the end is caught. */
    uint8_t *d = malloc(size ? size : 1);
    check(d != NULL);
    memcpy(d, data, size);

    fuzz_cookie(d, size, out);

    int t = proto_peek_type(d, size);
    check(t > 0 ? (t >= MSG_HELLO && t <= MSG_REPLAY_DEDUCTIONS) : (t >= PROTO_EINVAL));
    fuzz_messages(d, size, out);
    fuzz_snapshots(d, size, out);
    free(d);
    return 0;
}
