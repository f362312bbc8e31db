/*
 * test_protocol.c: the wire format (protocol/). Every message encodes to the bytes of its
 * example in docs/protocol.md (worked out by hand from the document's tables) and those
 * bytes decode to the example's fields; every message round-trips; every decoder
 * refuses every truncation, a wrong magic or type, trailing bytes and out-of-range fields;
 * quantisation stays within its stated bounds; a delta decodes to the same state as a
 * full snapshot; states of real worlds (s1, s4) survive encoding exactly; and no snapshot,
 * however large its state or adversarial its delta, exceeds 1,200 bytes.
 *
 * Stated quantisation bounds checked here: positions and lengths within 0.5 mm, linear
 * velocities within 0.5 mm/s, revolute axes within 0.5e-4 rad, angular velocities within
 * 0.5 mrad/s, quaternions within 1e-4 per component (after renormalising, sign aligned),
 * tensions within 50 N, capacity within 0.05 %.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "protocol.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define BUF 4096

/* An integer in [lo, hi], both bounds printed (cmocka's assert_in_range is unsigned; the
 * other printing asserts are tests/support/asserts.h's). */
#define assert_between(v, lo, hi)                                                                  \
    do {                                                                                           \
        long long v_ = (long long)(v), lo_ = (long long)(lo), hi_ = (long long)(hi);               \
        if (v_ < lo_ || v_ > hi_) {                                                                \
            print_error("%s = %lld is not in [%lld, %lld]\n", #v, v_, lo_, hi_);                   \
            fail();                                                                                \
        }                                                                                          \
    } while (0)

/* ------------------------------------------------------------------------------------------
 * Helpers
 */
static uint64_t rng_next(uint64_t *s)
{
    /* xorshift64*: deterministic, good enough for test data */
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return *s * 2685821657736338717ull;
}

static int32_t rng_i32(uint64_t *s)
{
    return (int32_t)(uint32_t)rng_next(s);
}

static double rng_unit(uint64_t *s)
{
    return (double)(rng_next(s) >> 11) / 9007199254740992.0;
}

/* Field-by-field equality of two quantised states (padding bytes are not compared). */
static int states_differ(const proto_state *a, const proto_state *b, char *why, size_t n)
{
#define DIFF(cond, ...)                                                                            \
    do {                                                                                           \
        if (cond) {                                                                                \
            snprintf(why, n, __VA_ARGS__);                                                         \
            return 1;                                                                              \
        }                                                                                          \
    } while (0)
    DIFF(a->tick != b->tick, "tick %u vs %u", a->tick, b->tick);
    DIFF(a->n_cranes != b->n_cranes || a->n_bodies != b->n_bodies || a->n_ropes != b->n_ropes,
         "counts");
    DIFF(a->paused != b->paused, "paused");
    DIFF(a->wind_dmps != b->wind_dmps || a->wind_dir_cdeg != b->wind_dir_cdeg, "wind");
    for (int c = 0; c < a->n_cranes; c++) {
        DIFF(a->n_axes[c] != b->n_axes[c], "n_axes[%d]", c);
        for (int i = 0; i < a->n_axes[c]; i++)
            DIFF(a->crane[c].q[i] != b->crane[c].q[i] || a->crane[c].qd[i] != b->crane[c].qd[i],
                 "crane %d axis %d", c, i);
        DIFF(a->crane[c].capacity_dpct != b->crane[c].capacity_dpct, "capacity %d", c);
        DIFF(a->crane[c].flags != b->crane[c].flags, "flags %d", c);
    }
    for (int i = 0; i < a->n_bodies; i++) {
        const proto_body *p = &a->body[i], *q = &b->body[i];
        for (int k = 0; k < 3; k++)
            DIFF(p->x[k] != q->x[k] || p->v[k] != q->v[k] || p->w[k] != q->w[k] ||
                     p->q3[k] != q->q3[k],
                 "body %d component %d", i, k);
        DIFF(p->q_big != q->q_big, "body %d q_big", i);
    }
    for (int r = 0; r < a->n_ropes; r++)
        DIFF(a->rope[r].tension != b->rope[r].tension || a->rope[r].length0 != b->rope[r].length0,
             "rope %d", r);
    return 0;
#undef DIFF
}

static void assert_states_equal(const proto_state *a, const proto_state *b)
{
    char why[128];
    if (states_differ(a, b, why, sizeof why)) {
        print_error("states differ: %s\n", why);
        fail();
    }
}

/* A state with every count at its maximum; values random (extreme = 0) or at the
 * extremes of their ranges (extreme = +1 maxima, -1 minima). */
static void max_state(proto_state *st, uint64_t *seed, int extreme, uint32_t tick)
{
    memset(st, 0, sizeof *st);
    st->tick = tick;
    st->n_cranes = SIM_MAX_CRANES;
    st->n_bodies = SIM_MAX_BODIES;
    st->n_ropes = SIM_MAX_ROPES;
    st->paused = 1;
    st->wind_dmps = extreme > 0 ? INT16_MAX : extreme < 0 ? INT16_MIN : (int16_t)rng_next(seed);
    st->wind_dir_cdeg = (int16_t)(extreme > 0   ? 18000
                                  : extreme < 0 ? -18000
                                                : (int)(rng_next(seed) % 36001) - 18000);
    for (int c = 0; c < SIM_MAX_CRANES; c++) {
        st->n_axes[c] = SIM_MAX_AXES;
        for (int a = 0; a < SIM_MAX_AXES; a++) {
            st->crane[c].q[a] = extreme > 0 ? INT32_MAX : extreme < 0 ? INT32_MIN : rng_i32(seed);
            st->crane[c].qd[a] = extreme > 0 ? INT32_MAX : extreme < 0 ? INT32_MIN : rng_i32(seed);
        }
        st->crane[c].capacity_dpct = extreme > 0   ? UINT16_MAX
                                     : extreme < 0 ? 0
                                                   : (uint16_t)rng_next(seed);
        st->crane[c].flags = (uint8_t)(extreme ? 0xf : rng_next(seed) & 0xf);
    }
    for (int b = 0; b < SIM_MAX_BODIES; b++) {
        proto_body *p = &st->body[b];
        for (int k = 0; k < 3; k++) {
            p->x[k] = extreme > 0 ? INT32_MAX : extreme < 0 ? INT32_MIN : rng_i32(seed);
            p->v[k] = extreme > 0 ? INT32_MAX : extreme < 0 ? INT32_MIN : rng_i32(seed);
            p->w[k] = extreme > 0 ? INT32_MAX : extreme < 0 ? INT32_MIN : rng_i32(seed);
            p->q3[k] = (int16_t)(extreme > 0   ? 32767
                                 : extreme < 0 ? -32767
                                               : (int)(rng_next(seed) % 65535) - 32767);
        }
        p->q_big = (uint8_t)(extreme > 0 ? 3 : extreme < 0 ? 0 : rng_next(seed) & 3);
    }
    for (int r = 0; r < SIM_MAX_ROPES; r++) {
        st->rope[r].tension = extreme > 0 ? INT32_MAX : extreme < 0 ? INT32_MIN : rng_i32(seed);
        st->rope[r].length0 = extreme > 0 ? INT32_MAX : extreme < 0 ? INT32_MIN : rng_i32(seed);
    }
}

/* A small state like a one-crane site. */
static void small_state(proto_state *st, uint32_t tick)
{
    memset(st, 0, sizeof *st);
    st->tick = tick;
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
    st->body[1].q_big = 0;
    st->body[1].q3[2] = 1234;
    st->body[1].w[2] = -17;
    st->n_ropes = 2;
    st->rope[0].tension = 4460;
    st->rope[0].length0 = 24500;
    st->rope[1].tension = 1100;
    st->rope[1].length0 = 3000;
    st->wind_dmps = 52;
    st->wind_dir_cdeg = -9000;
}

static scenario *load_scenario(const char *path)
{
    scenario *s = malloc(sizeof *s);
    char err[512];
    assert_non_null(s);
    int rc = scenario_load_file(s, path, NULL, 0, NULL, err, sizeof err);
    if (rc != 0)
        print_error("%s\n", err);
    assert_int_equal(rc, 0);
    return s;
}

/* ------------------------------------------------------------------------------------------
 * A sample of every message, with a decoder that reports only its code.
 */
typedef int (*decode_fn)(const uint8_t *buf, size_t len);

static int dec_hello(const uint8_t *b, size_t n)
{
    msg_hello m;
    return proto_decode_hello(b, n, &m);
}
static int dec_welcome(const uint8_t *b, size_t n)
{
    msg_welcome m;
    return proto_decode_welcome(b, n, &m);
}
static int dec_reject(const uint8_t *b, size_t n)
{
    msg_reject m;
    return proto_decode_reject(b, n, &m);
}
static int dec_input(const uint8_t *b, size_t n)
{
    msg_input m;
    return proto_decode_input(b, n, &m);
}
static int dec_ack(const uint8_t *b, size_t n)
{
    msg_ack m;
    return proto_decode_ack(b, n, &m);
}
static int dec_event(const uint8_t *b, size_t n)
{
    msg_event m;
    return proto_decode_event(b, n, &m);
}
static int dec_signal(const uint8_t *b, size_t n)
{
    msg_signal m;
    return proto_decode_signal(b, n, &m);
}
static int dec_instructor(const uint8_t *b, size_t n)
{
    msg_instructor m;
    return proto_decode_instructor(b, n, &m);
}
static int dec_list_request(const uint8_t *b, size_t n)
{
    return proto_decode_list_request(b, n);
}
static int dec_session_list(const uint8_t *b, size_t n)
{
    msg_session_list m;
    return proto_decode_session_list(b, n, &m);
}
static int dec_roster(const uint8_t *b, size_t n)
{
    msg_roster m;
    return proto_decode_roster(b, n, &m);
}
static int dec_replay_status(const uint8_t *b, size_t n)
{
    msg_replay_status m;
    return proto_decode_replay_status(b, n, &m);
}
static int dec_replay_marks(const uint8_t *b, size_t n)
{
    msg_replay_marks m;
    return proto_decode_replay_marks(b, n, &m);
}
static int dec_replay_deductions(const uint8_t *b, size_t n)
{
    static msg_replay_deductions m;
    return proto_decode_replay_deductions(b, n, &m);
}
static int dec_recording_list(const uint8_t *b, size_t n)
{
    msg_recording_list m;
    return proto_decode_recording_list(b, n, &m);
}
static int dec_scenario_list(const uint8_t *b, size_t n)
{
    static msg_scenario_list m;
    return proto_decode_scenario_list(b, n, &m);
}
static int dec_session_info(const uint8_t *b, size_t n)
{
    msg_session_info m;
    return proto_decode_session_info(b, n, &m);
}
static int dec_catch_up(const uint8_t *b, size_t n)
{
    msg_catch_up m;
    return proto_decode_catch_up(b, n, &m);
}
static int dec_snapshot_full(const uint8_t *b, size_t n)
{
    msg_snapshot m;
    return proto_decode_snapshot(b, n, NULL, &m);
}
static int dec_snapshot_delta(const uint8_t *b, size_t n)
{
    proto_state base;
    msg_snapshot m;
    small_state(&base, 100);
    return proto_decode_snapshot(b, n, &base, &m);
}

static const char scenario_text[] = "{\"name\": \"tiny\", \"cranes\": []}";

static msg_hello sample_hello(void)
{
    msg_hello m = {.version = PROTO_VERSION};
    snprintf(m.code, sizeof m.code, "K7Q2-M9XA-3PRT");
    snprintf(m.name, sizeof m.name, "J\xc3\xb6rg (operator)");
    return m;
}

static msg_welcome sample_welcome(void)
{
    msg_welcome m = {.client_id = 70001,
                     .role = ROLE_OPERATOR,
                     .crane = 1,
                     .session_id = 3,
                     .tick_hz = 60,
                     .snapshot_hz = 30,
                     .dt = 1.0 / 120.0,
                     .tick = 123456,
                     .scenario = scenario_text,
                     .scenario_len = sizeof scenario_text - 1};
    return m;
}

static msg_input sample_input(void)
{
    msg_input m = {.ack_tick = 9000, .n_axes = 3, .n_frames = 3};
    for (int f = 0; f < 3; f++) {
        m.frames[f].seq = 500u - (uint32_t)f;
        m.frames[f].lever[0] = (int16_t)(32767 - f);
        m.frames[f].lever[1] = -32767;
        m.frames[f].lever[2] = (int16_t)(f * 100);
        m.frames[f].switches = f == 0 ? SIM_SW_HALT : 0;
    }
    return m;
}

static msg_event sample_event(void)
{
    msg_event m = {.tick = 4242,
                   .type = EV_COLLISION,
                   .point = {12.345, -6.789, 0.5},
                   .value = 0.75,
                   .seq = 17};
    snprintf(m.a, sizeof m.a, "bundle");
    snprintf(m.b, sizeof m.b, "TC1/tower");
    return m;
}

static msg_instructor sample_wind(void)
{
    msg_instructor m = {
        .cmd = ICMD_SET_WIND, .session_id = 3, .wind = {12.5f, 1.25f, 3.0f, 8.0f}, .crane = -1};
    return m;
}

static void sample_session_list(msg_session_list *m)
{
    memset(m, 0, sizeof *m);
    m->n = 3;
    for (int i = 0; i < 3; i++) {
        m->s[i].session_id = (uint32_t)(i + 1);
        snprintf(m->s[i].scenario, sizeof m->s[i].scenario, "Scenario number %d", i);
        m->s[i].clients = (uint8_t)(i * 2);
        m->s[i].tick = (uint32_t)(1000 * i);
        m->s[i].paused = (uint8_t)(i == 1);
    }
}

static void sample_roster(msg_roster *m)
{
    memset(m, 0, sizeof *m);
    m->n = 3;
    const proto_role roles[3] = {ROLE_OPERATOR, ROLE_SIGNAL, ROLE_INSTRUCTOR};
    for (int i = 0; i < 3; i++) {
        m->c[i].client_id = (uint32_t)(100 + i);
        m->c[i].role = (uint8_t)roles[i];
        m->c[i].crane = (int8_t)(i == 0 ? 0 : -1);
        snprintf(m->c[i].name, sizeof m->c[i].name, "player %d", i);
        m->c[i].rtt_ms = (uint16_t)(20 + i);
    }
}

/* The MSG_REPLAY_DEDUCTIONS of docs/protocol.md 4.19: 5 points for a collision at step 300,
 * 3 for an LMI warning at step 1000. */
static void sample_replay_deductions(msg_replay_deductions *m)
{
    memset(m, 0, sizeof *m);
    m->n = 2;
    m->d[0].step = 300;
    m->d[0].points = 5;
    snprintf(m->d[0].rule, sizeof m->d[0].rule, "collision");
    snprintf(m->d[0].text, sizeof m->d[0].text, "post/bundle");
    m->d[1].step = 1000;
    m->d[1].points = 3;
    snprintf(m->d[1].rule, sizeof m->d[1].rule, "lmi_warning");
    snprintf(m->d[1].text, sizeof m->d[1].text, "TC1 90 %%");
}

typedef struct {
    const char *name;
    decode_fn decode;
    uint8_t buf[BUF];
    int len;
} sample;

#define N_SAMPLES 30

/* The MSG_SESSION_INFO of docs/protocol.md 4.17: session 3 "Lift", paused, tick 600; the
 * operator seat of TC1 (code 1111) held by Ana, the signal seat (2 places), empty. */
static void sample_session_info(msg_session_info *m)
{
    memset(m, 0, sizeof *m);
    m->session_id = 3;
    snprintf(m->scenario, sizeof m->scenario, "Lift");
    m->state = PROTO_SESSION_PAUSED;
    m->tick = 600;
    m->n_seats = 2;
    m->seat[0].role = ROLE_OPERATOR;
    snprintf(m->seat[0].crane, sizeof m->seat[0].crane, "TC1");
    snprintf(m->seat[0].code, sizeof m->seat[0].code, "1111");
    m->seat[0].capacity = 1;
    m->seat[1].role = ROLE_SIGNAL;
    m->seat[1].capacity = 2;
    m->n_holders = 1;
    m->holder[0].seat = 0;
    snprintf(m->holder[0].name, sizeof m->holder[0].name, "Ana");
}

/* The MSG_CATCH_UP of docs/protocol.md 4.18: at tick 2484, a STOP from "ground" given at
 * tick 2458 and answered; of two targets the first is done. */
static void sample_catch_up(msg_catch_up *m)
{
    memset(m, 0, sizeof *m);
    m->tick = 2484;
    m->flags = PROTO_CU_SIGNAL | PROTO_CU_ANSWERED;
    m->signal = SIG_STOP;
    m->signal_tick = 2458;
    snprintf(m->signaller, sizeof m->signaller, "ground");
    m->n_targets = 2;
    m->done = 0x1;
}

static msg_replay_status sample_replay_status(void)
{
    return (msg_replay_status){.step = 300,
                               .first_step = 0,
                               .last_step = 1000,
                               .dt = 1.0 / 120,
                               .speed = 4.0f,
                               .playing = 1,
                               .divergences = 0,
                               .recording_id = 7};
}

/* Encodes one valid sample of every message (and both snapshot kinds). */
static void make_samples(sample *sm)
{
    int k = 0;
    msg_hello h = sample_hello();
    sm[k] = (sample){"hello", dec_hello, {0}, 0};
    sm[k].len = proto_encode_hello(sm[k].buf, BUF, &h);
    k++;
    msg_welcome w = sample_welcome();
    sm[k] = (sample){"welcome", dec_welcome, {0}, 0};
    sm[k].len = proto_encode_welcome(sm[k].buf, BUF, &w);
    k++;
    msg_reject rj = {.reason = REJECT_VERSION};
    snprintf(rj.text, sizeof rj.text, "protocol version 9 not supported; this server accepts 1");
    sm[k] = (sample){"reject", dec_reject, {0}, 0};
    sm[k].len = proto_encode_reject(sm[k].buf, BUF, &rj);
    k++;
    msg_input in = sample_input();
    sm[k] = (sample){"input", dec_input, {0}, 0};
    sm[k].len = proto_encode_input(sm[k].buf, BUF, &in);
    k++;
    msg_ack ack = {.ack_tick = 77777};
    sm[k] = (sample){"ack", dec_ack, {0}, 0};
    sm[k].len = proto_encode_ack(sm[k].buf, BUF, &ack);
    k++;
    msg_event ev = sample_event();
    sm[k] = (sample){"event", dec_event, {0}, 0};
    sm[k].len = proto_encode_event(sm[k].buf, BUF, &ev);
    k++;
    msg_signal sg = {.signal = SIG_HOIST, .move_slowly = 1};
    sm[k] = (sample){"signal", dec_signal, {0}, 0};
    sm[k].len = proto_encode_signal(sm[k].buf, BUF, &sg);
    k++;
    msg_instructor iw = sample_wind();
    sm[k] = (sample){"instructor wind", dec_instructor, {0}, 0};
    sm[k].len = proto_encode_instructor(sm[k].buf, BUF, &iw);
    k++;
    msg_instructor ifa = {.cmd = ICMD_FAULT, .session_id = 3, .fault = FAULT_SLEW_JAM, .crane = 1};
    sm[k] = (sample){"instructor fault", dec_instructor, {0}, 0};
    sm[k].len = proto_encode_instructor(sm[k].buf, BUF, &ifa);
    k++;
    msg_instructor ip = {.cmd = ICMD_PAUSE, .session_id = 300000, .crane = -1};
    sm[k] = (sample){"instructor pause", dec_instructor, {0}, 0};
    sm[k].len = proto_encode_instructor(sm[k].buf, BUF, &ip);
    k++;
    sm[k] = (sample){"list request", dec_list_request, {0}, 0};
    sm[k].len = proto_encode_list_request(sm[k].buf, BUF);
    k++;
    msg_session_list sl;
    sample_session_list(&sl);
    sm[k] = (sample){"session list", dec_session_list, {0}, 0};
    sm[k].len = proto_encode_session_list(sm[k].buf, BUF, &sl);
    k++;
    msg_roster ro;
    sample_roster(&ro);
    sm[k] = (sample){"roster", dec_roster, {0}, 0};
    sm[k].len = proto_encode_roster(sm[k].buf, BUF, &ro);
    k++;
    msg_instructor isk = {.cmd = ICMD_SEEK, .session_id = 2, .crane = -1, .arg = 43200};
    sm[k] = (sample){"instructor seek", dec_instructor, {0}, 0};
    sm[k].len = proto_encode_instructor(sm[k].buf, BUF, &isk);
    k++;
    msg_instructor isp = {.cmd = ICMD_SPEED, .session_id = 2, .crane = -1, .speed = 0.25f};
    sm[k] = (sample){"instructor speed", dec_instructor, {0}, 0};
    sm[k].len = proto_encode_instructor(sm[k].buf, BUF, &isp);
    k++;
    msg_instructor inx = {.cmd = ICMD_NEXT_EVENT, .session_id = 2, .crane = -1, .event_type = 0};
    sm[k] = (sample){"instructor next event", dec_instructor, {0}, 0};
    sm[k].len = proto_encode_instructor(sm[k].buf, BUF, &inx);
    k++;
    msg_replay_status rs = sample_replay_status();
    sm[k] = (sample){"replay status", dec_replay_status, {0}, 0};
    sm[k].len = proto_encode_replay_status(sm[k].buf, BUF, &rs);
    k++;
    static msg_replay_marks mk;
    memset(&mk, 0, sizeof mk);
    mk.n = 3;
    mk.m[0].step = 10;
    mk.m[0].type = EV_COLLISION;
    mk.m[1].step = 10;
    mk.m[1].type = PEV_SIGNAL;
    mk.m[2].step = 5000;
    mk.m[2].type = EV_COMPLETE;
    sm[k] = (sample){"replay marks", dec_replay_marks, {0}, 0};
    sm[k].len = proto_encode_replay_marks(sm[k].buf, BUF, &mk);
    k++;
    static msg_replay_deductions dd;
    sample_replay_deductions(&dd);
    sm[k] = (sample){"replay deductions", dec_replay_deductions, {0}, 0};
    sm[k].len = proto_encode_replay_deductions(sm[k].buf, BUF, &dd);
    k++;
    msg_recording_list rl;
    memset(&rl, 0, sizeof rl);
    rl.n = 2;
    rl.r[0].id = 1;
    rl.r[0].start_unix_s = 1797580800;
    rl.r[0].duration_s = 612.5f;
    rl.r[0].result = 1;
    snprintf(rl.r[0].scenario, sizeof rl.r[0].scenario, "s0 tower lift");
    rl.r[1].id = 2;
    rl.r[1].start_unix_s = 1797584400;
    rl.r[1].duration_s = 30;
    rl.r[1].result = 3;
    sm[k] = (sample){"recording list", dec_recording_list, {0}, 0};
    sm[k].len = proto_encode_recording_list(sm[k].buf, BUF, &rl);
    k++;
    static msg_scenario_list scl;
    memset(&scl, 0, sizeof scl);
    scl.n = 2;
    snprintf(scl.e[0].file, sizeof scl.e[0].file, "s0.json");
    snprintf(scl.e[0].name, sizeof scl.e[0].name, "Tower");
    scl.e[0].n_cranes = 1;
    snprintf(scl.e[1].file, sizeof scl.e[1].file, "tandem.json");
    scl.e[1].n_cranes = 2;
    sm[k] = (sample){"scenario list", dec_scenario_list, {0}, 0};
    sm[k].len = proto_encode_scenario_list(sm[k].buf, BUF, &scl);
    k++;
    msg_session_info si;
    sample_session_info(&si);
    sm[k] = (sample){"session info", dec_session_info, {0}, 0};
    sm[k].len = proto_encode_session_info(sm[k].buf, BUF, &si);
    k++;
    msg_instructor iop = {.cmd = ICMD_OPEN_SESSION, .crane = -1, .scenario = "s0.json"};
    sm[k] = (sample){"instructor open session", dec_instructor, {0}, 0};
    sm[k].len = proto_encode_instructor(sm[k].buf, BUF, &iop);
    k++;
    msg_instructor itu = {.cmd = ICMD_SET_GUST, .session_id = 1, .crane = -1,
                          .gust_kind = PROTO_GUST_TURBULENCE, .gust = {1.5f, 0, 0}, .arg = 7};
    sm[k] = (sample){"instructor turbulence", dec_instructor, {0}, 0};
    sm[k].len = proto_encode_instructor(sm[k].buf, BUF, &itu);
    k++;
    msg_instructor igu = {.cmd = ICMD_SET_GUST, .session_id = 1, .crane = -1,
                          .gust_kind = PROTO_GUST_DISCRETE, .gust = {8, 0.5f, 2}};
    sm[k] = (sample){"instructor gust", dec_instructor, {0}, 0};
    sm[k].len = proto_encode_instructor(sm[k].buf, BUF, &igu);
    k++;
    msg_instructor idr = {.cmd = ICMD_FAULT, .session_id = 1, .crane = 0,
                          .fault = FAULT_LMI_DRIFT, .value = 25};
    sm[k] = (sample){"instructor lmi drift", dec_instructor, {0}, 0};
    sm[k].len = proto_encode_instructor(sm[k].buf, BUF, &idr);
    k++;
    msg_instructor ian = {.cmd = ICMD_FAULT, .session_id = 1, .crane = 0,
                          .fault = FAULT_LMI_FAIL, .announced = 1};
    sm[k] = (sample){"instructor announced fault", dec_instructor, {0}, 0};
    sm[k].len = proto_encode_instructor(sm[k].buf, BUF, &ian);
    k++;
    msg_catch_up cu;
    sample_catch_up(&cu);
    sm[k] = (sample){"catch up", dec_catch_up, {0}, 0};
    sm[k].len = proto_encode_catch_up(sm[k].buf, BUF, &cu);
    k++;
    proto_state base, cur;
    small_state(&base, 100);
    small_state(&cur, 103);
    cur.crane[0].q[0] += 40;
    cur.body[1].x[0] -= 3;
    cur.rope[0].tension += 1;
    sm[k] = (sample){"snapshot full", dec_snapshot_full, {0}, 0};
    sm[k].len = proto_encode_snapshot(sm[k].buf, BUF, &cur, NULL);
    k++;
    sm[k] = (sample){"snapshot delta", dec_snapshot_delta, {0}, 0};
    sm[k].len = proto_encode_snapshot(sm[k].buf, BUF, &cur, &base);
    k++;
    assert_int_equal(k, N_SAMPLES);
    for (int i = 0; i < k; i++) {
        if (sm[i].len <= 0)
            print_error("%s: encode failed: %s\n", sm[i].name, proto_strerror(sm[i].len));
        assert_cmp(sm[i].len, >, 0);
    }
}

/* ------------------------------------------------------------------------------------------
 * Bits, varints, strings
 */
static void test_bits_fill_each_byte_from_its_least_significant_bit(void **state)
{
    (void)state;
    uint8_t buf[4] = {0xff, 0xff, 0xff, 0xff};
    proto_writer w;
    proto_writer_init(&w, buf, sizeof buf);
    proto_write_bits(&w, 1, 1);      /* bit 0 */
    proto_write_bits(&w, 0x5, 3);    /* bits 1..3 = 101 */
    proto_write_bits(&w, 0xabc, 12); /* bits 4..15 */
    assert_int_equal(w.error, 0);
    assert_int_equal(proto_writer_bytes(&w), 2);
    assert_int_equal(buf[0], 0x1 | (0x5 << 1) | ((0xabc & 0xf) << 4));
    assert_int_equal(buf[1], 0xabc >> 4);
    proto_reader r;
    proto_reader_init(&r, buf, 2);
    assert_int_equal(proto_read_bits(&r, 1), 1);
    assert_int_equal(proto_read_bits(&r, 3), 5);
    assert_int_equal(proto_read_bits(&r, 12), 0xabc);
    assert_int_equal(proto_reader_finish(&r), 0);
    /* A byte-aligned 32-bit field is little-endian. */
    proto_writer_init(&w, buf, sizeof buf);
    proto_write_bits(&w, 0x11223344u, 32);
    assert_int_equal(buf[0], 0x44);
    assert_int_equal(buf[3], 0x11);
}

static void test_varints_match_the_worked_example_in_the_docs(void **state)
{
    (void)state;
    uint8_t buf[16];
    proto_writer w;
    /* 300 = 0b1_0010_1100 -> 0xac 0x02 */
    proto_writer_init(&w, buf, sizeof buf);
    proto_write_varint(&w, 300);
    assert_int_equal(proto_writer_bytes(&w), 2);
    assert_int_equal(buf[0], 0xac);
    assert_int_equal(buf[1], 0x02);
    /* zigzag: -3 -> 5, 3 -> 6, -1 -> 1 */
    const int64_t v[] = {0, -1, 1, -3, 3, -150, INT64_MIN, INT64_MAX, INT32_MIN, INT32_MAX};
    const uint8_t first[] = {0x00, 0x01, 0x02, 0x05, 0x06};
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++) {
        proto_writer_init(&w, buf, sizeof buf);
        proto_write_svarint(&w, v[i]);
        assert_int_equal(w.error, 0);
        if (i < sizeof first)
            assert_int_equal(buf[0], first[i]);
        proto_reader r;
        proto_reader_init(&r, buf, proto_writer_bytes(&w));
        assert_cmp(proto_read_svarint(&r), ==, v[i]);
        assert_int_equal(proto_reader_finish(&r), 0);
    }
    /* -150 -> zigzag 299 -> 0xab 0x02 */
    proto_writer_init(&w, buf, sizeof buf);
    proto_write_svarint(&w, -150);
    assert_int_equal(buf[0], 0xab);
    assert_int_equal(buf[1], 0x02);
    /* UINT64_MAX takes ten bytes. */
    proto_writer_init(&w, buf, sizeof buf);
    proto_write_varint(&w, UINT64_MAX);
    assert_int_equal(proto_writer_bytes(&w), 10);
}

static void test_a_varint_longer_than_ten_bytes_is_out_of_range(void **state)
{
    (void)state;
    uint8_t buf[12];
    memset(buf, 0x80, sizeof buf);
    buf[11] = 0;
    proto_reader r;
    proto_reader_init(&r, buf, sizeof buf);
    (void)proto_read_varint(&r);
    assert_int_equal(r.error, PROTO_ERANGE);
    /* 10th byte with more than bit 63 */
    memset(buf, 0xff, 9);
    buf[9] = 0x02;
    proto_reader_init(&r, buf, 10);
    (void)proto_read_varint(&r);
    assert_int_equal(r.error, PROTO_ERANGE);
}

static void test_the_sticky_error_stops_every_later_read_and_write(void **state)
{
    (void)state;
    uint8_t buf[2] = {0x12, 0x34};
    proto_reader r;
    proto_reader_init(&r, buf, sizeof buf);
    assert_int_equal(proto_read_bits(&r, 16), 0x3412);
    assert_int_equal(proto_read_bits(&r, 1), 0);
    assert_int_equal(r.error, PROTO_ETRUNC);
    assert_int_equal(proto_read_varint(&r), 0);
    assert_int_equal(r.bit, 16);
    assert_int_equal(proto_reader_finish(&r), PROTO_ETRUNC);

    uint8_t out[3] = {0, 0, 0xee};
    proto_writer w;
    proto_writer_init(&w, out, 2);
    proto_write_bits(&w, 0xfff, 12);
    proto_write_bits(&w, 0x3f, 6); /* does not fit: nothing of it is written */
    assert_int_equal(w.error, PROTO_ENOSPACE);
    proto_write_bits(&w, 1, 1);
    assert_int_equal(w.bit, 12);
    assert_int_equal(out[1], 0x0f);
    assert_int_equal(out[2], 0xee);
}

static void test_strings_are_length_limited_and_never_overrun_the_output(void **state)
{
    (void)state;
    uint8_t buf[64];
    proto_writer w;
    proto_writer_init(&w, buf, sizeof buf);
    proto_write_string(&w, "abcdefghij", 4); /* truncated to its limit */
    assert_int_equal(buf[0], 4);
    proto_write_string(&w, "h\xc3\xa9llo", 2); /* the limit would cut the UTF-8 e-acute */
    proto_reader r;
    proto_reader_init(&r, buf, proto_writer_bytes(&w));
    char out[8];
    proto_read_string(&r, out, sizeof out, 4);
    assert_string_equal(out, "abcd");
    proto_read_string(&r, out, sizeof out, 4);
    assert_string_equal(out, "h");
    assert_int_equal(proto_reader_finish(&r), 0);

    /* Longer than the reader's limit: out of range. */
    proto_reader_init(&r, buf, proto_writer_bytes(&w));
    proto_read_string(&r, out, sizeof out, 3);
    assert_int_equal(r.error, PROTO_ERANGE);
    assert_string_equal(out, "");
    /* Longer than the output buffer: truncated and terminated. */
    char small[3];
    proto_reader_init(&r, buf, proto_writer_bytes(&w));
    proto_read_string(&r, small, sizeof small, 4);
    assert_int_equal(r.error, 0);
    assert_string_equal(small, "ab");
    /* An embedded NUL is refused. */
    const uint8_t nul[] = {3, 'a', 0, 'b'};
    proto_reader_init(&r, nul, sizeof nul);
    proto_read_string(&r, out, sizeof out, 8);
    assert_int_equal(r.error, PROTO_ERANGE);
}

/* ------------------------------------------------------------------------------------------
 * Round trips
 */
static void test_hello_welcome_and_reject_round_trip(void **state)
{
    (void)state;
    uint8_t buf[BUF];
    msg_hello h = sample_hello(), h2;
    int n = proto_encode_hello(buf, sizeof buf, &h);
    assert_cmp(n, >, 0);
    assert_int_equal(buf[0], PROTO_MAGIC);
    assert_int_equal(buf[1], MSG_HELLO);
    assert_int_equal(buf[2] | (buf[3] << 8), PROTO_VERSION); /* version stays at offset 2 */
    assert_int_equal(proto_decode_hello(buf, (size_t)n, &h2), 0);
    assert_int_equal(h2.version, h.version);
    assert_string_equal(h2.code, h.code);
    assert_string_equal(h2.name, h.name);

    msg_welcome w = sample_welcome(), w2;
    n = proto_encode_welcome(buf, sizeof buf, &w);
    assert_cmp(n, >, 0);
    assert_int_equal(proto_decode_welcome(buf, (size_t)n, &w2), 0);
    assert_int_equal(w2.client_id, w.client_id);
    assert_int_equal(w2.role, w.role);
    assert_int_equal(w2.crane, w.crane);
    assert_int_equal(w2.session_id, w.session_id);
    assert_int_equal(w2.tick_hz, w.tick_hz);
    assert_int_equal(w2.snapshot_hz, w.snapshot_hz);
    assert_near(w2.dt, w.dt, 0);
    assert_int_equal(w2.tick, w.tick);
    assert_int_equal(w2.scenario_len, w.scenario_len);
    /* The scenario points into the received buffer, not NUL-terminated. */
    assert_int_equal((const uint8_t *)w2.scenario - buf, n - (int)w2.scenario_len);
    assert_memory_equal(w2.scenario, w.scenario, w.scenario_len);

    msg_welcome e = sample_welcome();
    e.scenario = NULL;
    e.scenario_len = 0;
    n = proto_encode_welcome(buf, sizeof buf, &e);
    assert_cmp(n, >, 0);
    assert_int_equal(proto_decode_welcome(buf, (size_t)n, &w2), 0);
    assert_int_equal(w2.scenario_len, 0);
    assert_non_null(w2.scenario);

    msg_reject rj = {.reason = REJECT_SEAT_TAKEN}, rj2;
    snprintf(rj.text, sizeof rj.text, "the operator seat of crane TC1 is taken");
    n = proto_encode_reject(buf, sizeof buf, &rj);
    assert_cmp(n, >, 0);
    assert_int_equal(proto_decode_reject(buf, (size_t)n, &rj2), 0);
    assert_int_equal(rj2.reason, rj.reason);
    assert_string_equal(rj2.text, rj.text);
}

static void test_input_and_ack_round_trip(void **state)
{
    (void)state;
    uint8_t buf[BUF];
    msg_input in = sample_input(), in2;
    int n = proto_encode_input(buf, sizeof buf, &in);
    assert_between(n, 1, PROTO_MAX_CLIENT_MSG);
    assert_int_equal(proto_decode_input(buf, (size_t)n, &in2), 0);
    assert_int_equal(in2.ack_tick, in.ack_tick);
    assert_int_equal(in2.n_axes, in.n_axes);
    assert_int_equal(in2.n_frames, in.n_frames);
    for (int f = 0; f < in.n_frames; f++) {
        assert_int_equal(in2.frames[f].seq, in.frames[f].seq);
        assert_int_equal(in2.frames[f].switches, in.frames[f].switches);
        for (int a = 0; a < in.n_axes; a++)
            assert_int_equal(in2.frames[f].lever[a], in.frames[f].lever[a]);
    }
    /* The largest input (docs/protocol.md 4.4: 97 bytes) fits the server's client message
     * limit: every varint at its 5 bytes (a u32 of 2^28 or more; the gaps too) but the
     * switches, whose every valid value fits one byte (0x3b: every bit, heave by winch),
     * 8 axes, 4 frames: 2 + 5 + 1 + 1 + 4 x (5 + 8 x 2 + 1). */
    msg_input big = {
        .ack_tick = UINT32_MAX, .n_axes = SIM_MAX_AXES, .n_frames = PROTO_INPUT_REDUNDANCY};
    for (int f = 0; f < PROTO_INPUT_REDUNDANCY; f++) {
        big.frames[f].seq = UINT32_MAX - (uint32_t)f * (1u << 28);
        big.frames[f].switches = SIM_SW_KNOWN & ~(1u << SIM_SW_HEAVE_SHIFT);
        for (int a = 0; a < SIM_MAX_AXES; a++)
            big.frames[f].lever[a] = -32767;
    }
    n = proto_encode_input(buf, sizeof buf, &big);
    printf("largest input: %d bytes\n", n);
    assert_int_equal(n, 97);
    assert_between(n, 1, PROTO_MAX_CLIENT_MSG);
    assert_int_equal(proto_decode_input(buf, (size_t)n, &in2), 0);
    assert_int_equal(in2.frames[3].seq, big.frames[3].seq);
    /* Ticked, every tick varint at 5 bytes too: 4 x 5 more, 117 bytes. */
    big.ticked = 1;
    for (int f = 0; f < PROTO_INPUT_REDUNDANCY; f++)
        big.frames[f].tick = UINT32_MAX - (uint32_t)f * (1u << 28);
    n = proto_encode_input(buf, sizeof buf, &big);
    printf("largest ticked input: %d bytes\n", n);
    assert_int_equal(n, 117);
    assert_int_equal(proto_decode_input(buf, (size_t)n, &in2), 0);
    assert_int_equal(in2.frames[3].tick, big.frames[3].tick);
    /* Ticks must not rise from a newer frame to an older one. */
    big.frames[2].tick = big.frames[1].tick + 1;
    assert_int_equal(proto_encode_input(buf, sizeof buf, &big), PROTO_EINVAL);
    big.ticked = 0;
    /* Sequence numbers must fall, newest first. */
    big.frames[1].seq = big.frames[0].seq;
    assert_int_equal(proto_encode_input(buf, sizeof buf, &big), PROTO_EINVAL);

    msg_ack a = {.ack_tick = 123456789}, a2;
    n = proto_encode_ack(buf, sizeof buf, &a);
    assert_cmp(n, >, 0);
    assert_int_equal(proto_decode_ack(buf, (size_t)n, &a2), 0);
    assert_int_equal(a2.ack_tick, a.ack_tick);
}

/* A deduction carries the step it is for and its points; a score its value. Type 54, the
 * spare after them, is not an event type (an encoder refuses it, as a decoder would). */
static void test_deduction_and_score_events_round_trip(void **state)
{
    (void)state;
    uint8_t buf[BUF];
    msg_event e = sample_event(), e2;
    e.type = PEV_DEDUCTION;
    snprintf(e.a, sizeof e.a, "stop_response");
    snprintf(e.b, sizeof e.b, "STOP at 5.0 s: not at rest in 2.0 s");
    e.value = 10;
    int n = proto_encode_event(buf, sizeof buf, &e);
    assert_cmp(n, >, 0);
    assert_int_equal(proto_decode_event(buf, (size_t)n, &e2), 0);
    assert_int_equal(e2.type, PEV_DEDUCTION);
    assert_int_equal(e2.tick, e.tick);
    assert_string_equal(e2.b, e.b);
    assert_near(e2.value, 10, 0);
    e.type = PEV_SCORE;
    e.value = 77.3083333;
    n = proto_encode_event(buf, sizeof buf, &e);
    assert_cmp(n, >, 0);
    assert_int_equal(proto_decode_event(buf, (size_t)n, &e2), 0);
    assert_int_equal(e2.type, PEV_SCORE);
    assert_near(e2.value, (double)(float)77.3083333, 0);
    e.type = 54;
    assert_cmp(proto_encode_event(buf, sizeof buf, &e), <, 0);
}

static void test_events_signals_and_instructor_commands_round_trip(void **state)
{
    (void)state;
    uint8_t buf[BUF];
    msg_event e = sample_event(), e2;
    int n = proto_encode_event(buf, sizeof buf, &e);
    assert_cmp(n, >, 0);
    assert_int_equal(proto_decode_event(buf, (size_t)n, &e2), 0);
    assert_int_equal(e2.tick, e.tick);
    assert_int_equal(e2.seq, e.seq);
    assert_int_equal(e2.type, e.type);
    assert_string_equal(e2.a, e.a);
    assert_string_equal(e2.b, e.b);
    assert_near(e2.point.x, e.point.x, 0.0005);
    assert_near(e2.point.y, e.point.y, 0.0005);
    assert_near(e2.point.z, e.point.z, 0.0005);
    assert_near(e2.value, (double)(float)e.value, 0);
    /* Full-length part names survive. */
    memset(e.a, 'x', sizeof e.a - 1);
    e.a[sizeof e.a - 1] = '\0';
    e.type = PEV_DEADMAN;
    n = proto_encode_event(buf, sizeof buf, &e);
    assert_cmp(n, >, 0);
    assert_int_equal(proto_decode_event(buf, (size_t)n, &e2), 0);
    assert_string_equal(e2.a, e.a);
    e.value = NAN;
    assert_int_equal(proto_encode_event(buf, sizeof buf, &e), PROTO_EINVAL);

    for (int s = 0; s < SIG__COUNT; s++) {
        msg_signal sg = {.signal = (uint8_t)s, .move_slowly = (uint8_t)(s & 1)}, sg2;
        n = proto_encode_signal(buf, sizeof buf, &sg);
        assert_int_equal(n, 4);
        assert_int_equal(proto_decode_signal(buf, (size_t)n, &sg2), 0);
        assert_int_equal(sg2.signal, sg.signal);
        assert_int_equal(sg2.move_slowly, sg.move_slowly);
    }

    for (int cmd = ICMD_PAUSE; cmd <= ICMD_LIST_RECORDINGS; cmd++) {
        msg_instructor m = {.cmd = (uint8_t)cmd, .session_id = 42, .crane = -1}, m2;
        if (cmd == ICMD_SPEED)
            m.speed = 2.0f;
        if (cmd == ICMD_SEEK || cmd == ICMD_OPEN_RECORDING)
            m.arg = 123456789;
        if (cmd == ICMD_NEXT_EVENT || cmd == ICMD_PREV_EVENT)
            m.event_type = PROTO_ANY_EVENT;
        if (cmd == ICMD_SET_WIND)
            m = sample_wind();
        if (cmd == ICMD_FAULT) {
            m.fault = FAULT_HOIST_BRAKE;
            m.crane = 0;
        }
        n = proto_encode_instructor(buf, sizeof buf, &m);
        assert_cmp(n, >, 0);
        assert_int_equal(proto_decode_instructor(buf, (size_t)n, &m2), 0);
        assert_int_equal(m2.cmd, m.cmd);
        assert_int_equal(m2.session_id, m.session_id);
        assert_memory_equal(m2.wind, m.wind, sizeof m.wind);
        assert_int_equal(m2.fault, m.fault);
        assert_int_equal(m2.crane, m.crane);
        assert_int_equal(m2.arg, m.arg);
        assert_int_equal(m2.event_type, m.event_type);
        assert_memory_equal(&m2.speed, &m.speed, sizeof m.speed);
    }
    n = proto_encode_list_request(buf, sizeof buf);
    assert_int_equal(n, 2);
    assert_int_equal(proto_decode_list_request(buf, (size_t)n), 0);
}

/* The replay messages against the bytes docs/protocol.md gives for them, then round trips. */
static void test_replay_messages_match_the_documented_bytes_and_round_trip(void **state)
{
    (void)state;
    uint8_t buf[8192];
    /* docs/protocol.md 4.9: SEEK of session 2 to step 43200. */
    msg_instructor m = {.cmd = ICMD_SEEK, .session_id = 2, .crane = -1, .arg = 43200}, m2;
    static const uint8_t seek[] = {0x43, 0x09, 0x08, 0x02, 0xc0, 0xd1, 0x02};
    int n = proto_encode_instructor(buf, sizeof buf, &m);
    assert_int_equal(n, (int)sizeof seek);
    assert_memory_equal(buf, seek, sizeof seek);
    assert_int_equal(proto_decode_instructor(seek, sizeof seek, &m2), 0);
    assert_int_equal(m2.cmd, ICMD_SEEK);
    assert_int_equal(m2.arg, 43200);
    /* SPEED 4x: f32 4.0 = 00 00 80 40. */
    static const uint8_t speed[] = {0x43, 0x09, 0x09, 0x02, 0x00, 0x00, 0x80, 0x40};
    m = (msg_instructor){.cmd = ICMD_SPEED, .session_id = 2, .crane = -1, .speed = 4.0f};
    n = proto_encode_instructor(buf, sizeof buf, &m);
    assert_int_equal(n, (int)sizeof speed);
    assert_memory_equal(buf, speed, sizeof speed);
    m.speed = 32.0f;
    assert_int_equal(proto_encode_instructor(buf, sizeof buf, &m), PROTO_EINVAL);
    m.speed = 0.1f;
    assert_int_equal(proto_encode_instructor(buf, sizeof buf, &m), PROTO_EINVAL);
    /* REPLAY_STATUS: step 300 of 0..1000, dt 1/120, 4x, playing, 0 divergences, id 7. */
    static const uint8_t status[] = {0x43, 0x0d, 0xac, 0x02, 0x00, 0xe8, 0x07, 0x11,
                                     0x11, 0x11, 0x11, 0x11, 0x11, 0x81, 0x3f, 0x00,
                                     0x00, 0x80, 0x40, 0x01, 0x00, 0x07};
    msg_replay_status rs = sample_replay_status(), rs2;
    n = proto_encode_replay_status(buf, sizeof buf, &rs);
    assert_int_equal(n, (int)sizeof status);
    assert_memory_equal(buf, status, sizeof status);
    assert_int_equal(proto_decode_replay_status(status, sizeof status, &rs2), 0);
    assert_int_equal(rs2.step, 300);
    assert_int_equal(rs2.last_step, 1000);
    assert_int_equal(rs2.playing, 1);
    assert_int_equal(rs2.recording_id, 7);
    assert_memory_equal(&rs2.dt, &rs.dt, sizeof rs.dt);
    rs.step = 1001; /* past the end */
    assert_int_equal(proto_encode_replay_status(buf, sizeof buf, &rs), PROTO_EINVAL);
    /* REPLAY_MARKS: steps as gaps from the previous mark. */
    static msg_replay_marks mk, mk2;
    memset(&mk, 0, sizeof mk);
    mk.n = 2;
    mk.m[0].step = 10;
    mk.m[0].type = EV_COLLISION;
    mk.m[1].step = 200;
    mk.m[1].type = PEV_SIGNAL;
    static const uint8_t marks[] = {0x43, 0x0e, 0x02, 0x0a, 0x00, 0xbe, 0x01, 0x20};
    n = proto_encode_replay_marks(buf, sizeof buf, &mk);
    assert_int_equal(n, (int)sizeof marks);
    assert_memory_equal(buf, marks, sizeof marks);
    assert_int_equal(proto_decode_replay_marks(marks, sizeof marks, &mk2), 0);
    assert_int_equal(mk2.n, 2);
    assert_int_equal(mk2.m[1].step, 200);
    assert_int_equal(mk2.m[1].type, PEV_SIGNAL);
    mk.m[1].step = 5; /* marks go forward */
    assert_int_equal(proto_encode_replay_marks(buf, sizeof buf, &mk), PROTO_EINVAL);
    /* RECORDING_LIST round trip. */
    msg_recording_list rl, rl2;
    memset(&rl, 0, sizeof rl);
    rl.n = 1;
    rl.r[0].id = 12;
    snprintf(rl.r[0].scenario, sizeof rl.r[0].scenario, "s4 LR 1600 critical lift");
    rl.r[0].start_unix_s = 1797580800;
    rl.r[0].duration_s = 1234.5f;
    rl.r[0].result = 2;
    n = proto_encode_recording_list(buf, sizeof buf, &rl);
    assert_cmp(n, >, 0);
    assert_int_equal(proto_decode_recording_list(buf, (size_t)n, &rl2), 0);
    assert_int_equal(rl2.n, 1);
    assert_int_equal(rl2.r[0].id, 12);
    assert_string_equal(rl2.r[0].scenario, rl.r[0].scenario);
    assert_int_equal(rl2.r[0].start_unix_s, 1797580800);
    assert_int_equal(rl2.r[0].result, 2);
    rl.r[0].result = 4;
    assert_int_equal(proto_encode_recording_list(buf, sizeof buf, &rl), PROTO_EINVAL);
}

/* ------------------------------------------------------------------------------------------
 * The documented bytes. Each message against its example in docs/protocol.md, the bytes
 * worked out by hand from the document's tables (not by running the encoder): the example's
 * struct encodes to exactly those bytes, and those bytes decode to the example's fields. An
 * encoder and a decoder that drifted away from the document together would still
 * round-trip; they would not meet these.
 */

/* Writes up to 48 bytes as hex ("43 06 ..."). */
static void hex(char *out, size_t cap, const uint8_t *p, size_t n)
{
    size_t k = 0;
    out[0] = '\0';
    for (size_t i = 0; i < n && i < 48 && k + 4 < cap; i++)
        k += (size_t)snprintf(out + k, cap - k, "%02x ", p[i]);
    if (n > 48 && k + 4 < cap)
        snprintf(out + k, cap - k, "...");
}

/* An encoder's result (n bytes, or its error) against the documented bytes. */
static void assert_bytes(const char *what, const uint8_t *got, int n, const uint8_t *want,
                         size_t want_n)
{
    if (n == (int)want_n && memcmp(got, want, want_n) == 0)
        return;
    char g[200], w[200];
    hex(g, sizeof g, got, n > 0 ? (size_t)n : 0);
    hex(w, sizeof w, want, want_n);
    print_error("%s: encoded %d bytes%s%s, docs/protocol.md has %zu:\n  encoded    %s\n"
                "  documented %s\n",
                what, n, n < 0 ? ": " : "", n < 0 ? proto_strerror(n) : "", want_n, g, w);
    fail();
}

/* 4.19 REPLAY_DEDUCTIONS against its documented bytes, its refusals and its largest size. */
static void test_replay_deductions_match_the_documented_bytes(void **state)
{
    (void)state;
    uint8_t buf[1024];
    int n;
    /* REPLAY_DEDUCTIONS (4.19): sample_replay_deductions(). 300 = ac 02 (section 3's worked
     * example), 700 = 5 x 128 + 60 = bc 05, 5.0f = 0x40a00000, 3.0f = 0x40400000. */
    static const uint8_t ded[] = {
        0x43, 0x13, 0x02,                                                       /* type 19, n 2 */
        0xac, 0x02, 0x00, 0x00, 0xa0, 0x40,                                     /* 300, 5 points */
        0x09, 0x63, 0x6f, 0x6c, 0x6c, 0x69, 0x73, 0x69, 0x6f, 0x6e,             /* collision */
        0x0b, 0x70, 0x6f, 0x73, 0x74, 0x2f, 0x62, 0x75, 0x6e, 0x64, 0x6c, 0x65, /* post/bundle */
        0xbc, 0x05, 0x00, 0x00, 0x40, 0x40,                                     /* +700, 3 points */
        0x0b, 0x6c, 0x6d, 0x69, 0x5f, 0x77, 0x61, 0x72, 0x6e, 0x69, 0x6e, 0x67, /* lmi_warning */
        0x08, 0x54, 0x43, 0x31, 0x20, 0x39, 0x30, 0x20, 0x25};                  /* TC1 90 % */
    static msg_replay_deductions dd, dd2;
    sample_replay_deductions(&dd);
    n = proto_encode_replay_deductions(buf, sizeof buf, &dd);
    assert_bytes("REPLAY_DEDUCTIONS", buf, n, ded, sizeof ded);
    assert_int_equal(proto_decode_replay_deductions(ded, sizeof ded, &dd2), 0);
    assert_int_equal(dd2.n, 2);
    assert_int_equal(dd2.d[0].step, 300);
    assert_near(dd2.d[0].points, 5.0, 0.0);
    assert_string_equal(dd2.d[0].rule, "collision");
    assert_string_equal(dd2.d[0].text, "post/bundle");
    assert_int_equal(dd2.d[1].step, 1000);
    assert_near(dd2.d[1].points, 3.0, 0.0);
    assert_string_equal(dd2.d[1].rule, "lmi_warning");
    assert_string_equal(dd2.d[1].text, "TC1 90 %");
    /* refused both ways: negative or NaN points, steps going back, more than the maximum */
    uint8_t bad[sizeof ded];
    memcpy(bad, ded, sizeof ded);
    bad[8] = 0xc0; /* -5.0f */
    assert_int_equal(proto_decode_replay_deductions(bad, sizeof bad, &dd2), PROTO_ERANGE);
    assert_int_equal(dd2.n, 0);
    bad[8] = 0x7f, bad[7] = 0xc0; /* 0x7fc00000: NaN */
    assert_int_equal(proto_decode_replay_deductions(bad, sizeof bad, &dd2), PROTO_ERANGE);
    dd.d[1].points = -1;
    assert_int_equal(proto_encode_replay_deductions(buf, sizeof buf, &dd), PROTO_EINVAL);
    dd.d[1].points = NAN;
    assert_int_equal(proto_encode_replay_deductions(buf, sizeof buf, &dd), PROTO_EINVAL);
    sample_replay_deductions(&dd);
    dd.d[1].step = 299;
    assert_int_equal(proto_encode_replay_deductions(buf, sizeof buf, &dd), PROTO_EINVAL);
    sample_replay_deductions(&dd);
    dd.n = PROTO_MAX_DEDUCTIONS + 1;
    assert_int_equal(proto_encode_replay_deductions(buf, sizeof buf, &dd), PROTO_EINVAL);
    static const uint8_t too_many[] = {0x43, 0x13, 0x81, 0x02}; /* n = 257 */
    assert_int_equal(proto_decode_replay_deductions(too_many, sizeof too_many, &dd2), PROTO_ERANGE);
    /* the largest: every deduction with 65-byte words, in PROTO_MAX_DEDUCTIONS_MSG bytes */
    memset(&dd, 0, sizeof dd);
    dd.n = PROTO_MAX_DEDUCTIONS;
    for (int i = 0; i < dd.n; i++) {
        dd.d[i].step = PROTO_MAX_STEP; /* the first gap in 8 bytes */
        dd.d[i].points = 25;
        memset(dd.d[i].rule, 'r', PROTO_DEDUCTION_STR_MAX);
        memset(dd.d[i].text, 't', PROTO_DEDUCTION_STR_MAX);
    }
    static uint8_t big[PROTO_MAX_DEDUCTIONS_MSG];
    n = proto_encode_replay_deductions(big, sizeof big, &dd);
    assert_in_range(n, 1, sizeof big);
    assert_int_equal(proto_decode_replay_deductions(big, (size_t)n, &dd2), 0);
    assert_int_equal(dd2.n, PROTO_MAX_DEDUCTIONS);
    assert_string_equal(dd2.d[255].text, dd.d[255].text);
}

static void test_handshake_messages_match_the_documented_bytes(void **state)
{
    (void)state;
    uint8_t buf[BUF];
    int n;

    /* 4.1 HELLO: version 8, code "K7Q2-M9XA", name "operator one". */
    static const uint8_t hello[] = {0x43, 0x01, 0x08, 0x00, 0x09, 0x4b, 0x37, 0x51, 0x32,
                                    0x2d, 0x4d, 0x39, 0x58, 0x41, 0x0c, 0x6f, 0x70, 0x65,
                                    0x72, 0x61, 0x74, 0x6f, 0x72, 0x20, 0x6f, 0x6e, 0x65};
    msg_hello h = {.version = 8}, h2;
    snprintf(h.code, sizeof h.code, "K7Q2-M9XA");
    snprintf(h.name, sizeof h.name, "operator one");
    n = proto_encode_hello(buf, sizeof buf, &h);
    assert_bytes("HELLO", buf, n, hello, sizeof hello);
    assert_int_equal(proto_decode_hello(hello, sizeof hello, &h2), 0);
    assert_int_equal(h2.version, 8);
    assert_string_equal(h2.code, "K7Q2-M9XA");
    assert_string_equal(h2.name, "operator one");

    /* 4.2 WELCOME: client 5, a signal person (crane -1), session 1, 60 Hz ticks, 30 Hz
     * snapshots, dt 1/120 s, tick 600, the scenario "{}". */
    static const uint8_t welcome[] = {0x43, 0x02, 0x05, 0x00, 0x00, 0x00, 0x02, 0xff,
                                      0x01, 0x00, 0x00, 0x00, 0x3c, 0x00, 0x1e, 0x00,
                                      0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x81, 0x3f,
                                      0x58, 0x02, 0x00, 0x00, 0x02, 0x7b, 0x7d};
    msg_welcome w = {.client_id = 5,
                     .role = ROLE_SIGNAL,
                     .crane = -1,
                     .session_id = 1,
                     .tick_hz = 60,
                     .snapshot_hz = 30,
                     .dt = 1.0 / 120.0,
                     .tick = 600,
                     .scenario = "{}",
                     .scenario_len = 2},
                w2;
    n = proto_encode_welcome(buf, sizeof buf, &w);
    assert_bytes("WELCOME", buf, n, welcome, sizeof welcome);
    assert_int_equal(proto_decode_welcome(welcome, sizeof welcome, &w2), 0);
    assert_int_equal(w2.client_id, 5);
    assert_int_equal(w2.role, ROLE_SIGNAL);
    assert_int_equal(w2.crane, -1);
    assert_int_equal(w2.session_id, 1);
    assert_int_equal(w2.tick_hz, 60);
    assert_int_equal(w2.snapshot_hz, 30);
    assert_near(w2.dt, 1.0 / 120.0, 0);
    assert_int_equal(w2.tick, 600);
    assert_int_equal(w2.scenario_len, 2);
    assert_int_equal((const uint8_t *)w2.scenario - welcome, 29); /* into the message */
    assert_memory_equal(w2.scenario, "{}", 2);

    /* 4.3 REJECT: REJECT_BAD_CODE, "no such code". */
    static const uint8_t reject[] = {0x43, 0x03, 0x01, 0x0c, 0x6e, 0x6f, 0x20, 0x73,
                                     0x75, 0x63, 0x68, 0x20, 0x63, 0x6f, 0x64, 0x65};
    msg_reject rj = {.reason = REJECT_BAD_CODE}, rj2;
    snprintf(rj.text, sizeof rj.text, "no such code");
    n = proto_encode_reject(buf, sizeof buf, &rj);
    assert_bytes("REJECT", buf, n, reject, sizeof reject);
    assert_int_equal(proto_decode_reject(reject, sizeof reject, &rj2), 0);
    assert_int_equal(rj2.reason, REJECT_BAD_CODE);
    assert_string_equal(rj2.text, "no such code");
}

static void test_input_and_ack_match_the_documented_bytes(void **state)
{
    (void)state;
    uint8_t buf[BUF];
    int n;

    /* 4.4 INPUT: ack_tick 300, 3 axes, 2 frames: seq 41 with levers 32767, -32767, 0 and
     * SIM_SW_HALT, heave compensation by the crane and the hoist's fast gear (0x25), then
     * seq 40 (gap 1) with levers 16384, 0, -1 and no switches. */
    static const uint8_t input[] = {0x43, 0x04, 0xac, 0x02, 0x03, 0x02, 0x29, 0xff,
                                    0x7f, 0x01, 0x80, 0x00, 0x00, 0x25, 0x01, 0x00,
                                    0x40, 0x00, 0x00, 0xff, 0xff, 0x00};
    msg_input in = {.ack_tick = 300, .n_axes = 3, .n_frames = 2}, in2;
    in.frames[0] = (proto_input_frame){
        .seq = 41,
        .lever = {32767, -32767, 0},
        .switches = SIM_SW_HALT | (1u << SIM_SW_HEAVE_SHIFT) | SIM_SW_HOIST_FAST};
    in.frames[1] = (proto_input_frame){.seq = 40, .lever = {16384, 0, -1}, .switches = 0};
    n = proto_encode_input(buf, sizeof buf, &in);
    assert_bytes("INPUT", buf, n, input, sizeof input);
    assert_int_equal(proto_decode_input(input, sizeof input, &in2), 0);
    assert_int_equal(in2.ack_tick, 300);
    assert_int_equal(in2.n_axes, 3);
    assert_int_equal(in2.n_frames, 2);
    for (int f = 0; f < 2; f++) {
        assert_int_equal(in2.frames[f].seq, in.frames[f].seq);
        assert_int_equal(in2.frames[f].switches, in.frames[f].switches);
        for (int a = 0; a < 3; a++)
            assert_int_equal(in2.frames[f].lever[a], in.frames[f].lever[a]);
    }
    assert_int_equal(in2.frames[0].switches, 0x25);
    assert_int_equal(in2.ticked, 0);
    assert_int_equal(in2.frames[0].tick, 0);

    /* 4.4 INPUT, ticked: the same frames meant for ticks 1000 and 998 (n_frames 0x82; frame
     * 0's tick 1000 as a varint e8 07, frame 1's 2 below it). */
    static const uint8_t ticked[] = {0x43, 0x04, 0xac, 0x02, 0x03, 0x82, 0x29, 0xe8, 0x07,
                                     0xff, 0x7f, 0x01, 0x80, 0x00, 0x00, 0x25, 0x01, 0x02,
                                     0x00, 0x40, 0x00, 0x00, 0xff, 0xff, 0x00};
    in.ticked = 1;
    in.frames[0].tick = 1000;
    in.frames[1].tick = 998;
    n = proto_encode_input(buf, sizeof buf, &in);
    assert_bytes("INPUT (ticked)", buf, n, ticked, sizeof ticked);
    assert_int_equal(proto_decode_input(ticked, sizeof ticked, &in2), 0);
    assert_int_equal(in2.ticked, 1);
    assert_int_equal(in2.n_frames, 2);
    assert_int_equal(in2.frames[0].tick, 1000);
    assert_int_equal(in2.frames[1].tick, 998);
    assert_int_equal(in2.frames[1].seq, 40);
    assert_int_equal(in2.frames[1].lever[0], 16384);

    /* 4.5 ACK: ack_tick 100000. */
    static const uint8_t ack[] = {0x43, 0x05, 0xa0, 0x8d, 0x06};
    msg_ack a = {.ack_tick = 100000}, a2;
    n = proto_encode_ack(buf, sizeof buf, &a);
    assert_bytes("ACK", buf, n, ack, sizeof ack);
    assert_int_equal(proto_decode_ack(ack, sizeof ack, &a2), 0);
    assert_int_equal(a2.ack_tick, 100000);
}

static void test_events_signals_and_instructor_commands_match_the_documented_bytes(void **state)
{
    (void)state;
    uint8_t buf[BUF];
    int n;

    /* 4.7 EVENT: number 17, tick 4242, a collision of "bundle" with "ground" at
     * (12.345, -6.789, 0.5) m at 0.75 m/s. */
    static const uint8_t event[] = {0x43, 0x07, 0x11, 0x92, 0x21, 0x00, 0x06, 0x62,
                                    0x75, 0x6e, 0x64, 0x6c, 0x65, 0x06, 0x67, 0x72,
                                    0x6f, 0x75, 0x6e, 0x64, 0xf2, 0xc0, 0x01, 0x89,
                                    0x6a, 0xe8, 0x07, 0x00, 0x00, 0x40, 0x3f};
    msg_event e = {.seq = 17,
                   .tick = 4242,
                   .type = EV_COLLISION,
                   .point = {12.345, -6.789, 0.5},
                   .value = 0.75},
              e2;
    snprintf(e.a, sizeof e.a, "bundle");
    snprintf(e.b, sizeof e.b, "ground");
    n = proto_encode_event(buf, sizeof buf, &e);
    assert_bytes("EVENT", buf, n, event, sizeof event);
    assert_int_equal(proto_decode_event(event, sizeof event, &e2), 0);
    assert_int_equal(e2.seq, 17);
    assert_int_equal(e2.tick, 4242);
    assert_int_equal(e2.type, EV_COLLISION);
    assert_string_equal(e2.a, "bundle");
    assert_string_equal(e2.b, "ground");
    assert_near(e2.point.x, 12.345, 1e-12);
    assert_near(e2.point.y, -6.789, 1e-12);
    assert_near(e2.point.z, 0.5, 1e-12);
    assert_near(e2.value, 0.75, 0);

    /* 4.8 SIGNAL: HOIST with MOVE SLOWLY. */
    static const uint8_t signal[] = {0x43, 0x08, 0x02, 0x01};
    msg_signal sg = {.signal = SIG_HOIST, .move_slowly = 1}, sg2;
    n = proto_encode_signal(buf, sizeof buf, &sg);
    assert_bytes("SIGNAL", buf, n, signal, sizeof signal);
    assert_int_equal(proto_decode_signal(signal, sizeof signal, &sg2), 0);
    assert_int_equal(sg2.signal, SIG_HOIST);
    assert_int_equal(sg2.move_slowly, 1);
    assert_int_equal(sg2.addressed, 0);
    /* ... and LOWER to the crane of index 1 only (a lift director's). */
    static const uint8_t signal_to[] = {0x43, 0x08, 0x03, 0x00, 0x01};
    sg = (msg_signal){.signal = SIG_LOWER, .addressed = 1, .crane = 1};
    n = proto_encode_signal(buf, sizeof buf, &sg);
    assert_bytes("SIGNAL to crane 1", buf, n, signal_to, sizeof signal_to);
    assert_int_equal(proto_decode_signal(signal_to, sizeof signal_to, &sg2), 0);
    assert_int_equal(sg2.signal, SIG_LOWER);
    assert_int_equal(sg2.move_slowly, 0);
    assert_int_equal(sg2.addressed, 1);
    assert_int_equal(sg2.crane, 1);
    /* A crane index no session has (SIM_MAX_CRANES), and a sixth byte, are refused. */
    static const uint8_t signal_bad[] = {0x43, 0x08, 0x03, 0x00, 0x04};
    assert_int_equal(proto_decode_signal(signal_bad, sizeof signal_bad, &sg2), PROTO_ERANGE);
    static const uint8_t signal_long[] = {0x43, 0x08, 0x03, 0x00, 0x01, 0x00};
    assert_int_not_equal(proto_decode_signal(signal_long, sizeof signal_long, &sg2), 0);

    /* 4.9 INSTRUCTOR SET_WIND: session 1, 12 m/s towards 1.5 rad, gust 3 m/s every 8 s. */
    static const uint8_t wind[] = {0x43, 0x09, 0x04, 0x01, 0x00, 0x00, 0x40, 0x41, 0x00, 0x00,
                                   0xc0, 0x3f, 0x00, 0x00, 0x40, 0x40, 0x00, 0x00, 0x00, 0x41};
    msg_instructor m = {.cmd = ICMD_SET_WIND,
                        .session_id = 1,
                        .wind = {12, 1.5f, 3, 8},
                        .crane = -1},
                   m2;
    n = proto_encode_instructor(buf, sizeof buf, &m);
    assert_bytes("INSTRUCTOR SET_WIND", buf, n, wind, sizeof wind);
    assert_int_equal(proto_decode_instructor(wind, sizeof wind, &m2), 0);
    assert_int_equal(m2.cmd, ICMD_SET_WIND);
    assert_int_equal(m2.session_id, 1);
    for (int i = 0; i < 4; i++)
        assert_near(m2.wind[i], m.wind[i], 0);

    /* 4.9 INSTRUCTOR FAULT: session 1, the slew drive of every crane. */
    static const uint8_t fault[] = {0x43, 0x09, 0x05, 0x01, 0x02, 0xff};
    m = (msg_instructor){.cmd = ICMD_FAULT, .session_id = 1, .fault = FAULT_SLEW_JAM, .crane = -1};
    n = proto_encode_instructor(buf, sizeof buf, &m);
    assert_bytes("INSTRUCTOR FAULT", buf, n, fault, sizeof fault);
    assert_int_equal(proto_decode_instructor(fault, sizeof fault, &m2), 0);
    assert_int_equal(m2.cmd, ICMD_FAULT);
    assert_int_equal(m2.session_id, 1);
    assert_int_equal(m2.fault, FAULT_SLEW_JAM);
    assert_int_equal(m2.crane, -1);
    assert_int_equal(m2.announced, 0);

    /* 4.9 INSTRUCTOR FAULT, announced: session 1, crane 0's LMI out of service, the crew
     * told (the fault byte's bit 7: 0x80 | 3). */
    static const uint8_t announced[] = {0x43, 0x09, 0x05, 0x01, 0x83, 0x00};
    m = (msg_instructor){
        .cmd = ICMD_FAULT, .session_id = 1, .fault = FAULT_LMI_FAIL, .crane = 0, .announced = 1};
    n = proto_encode_instructor(buf, sizeof buf, &m);
    assert_bytes("INSTRUCTOR FAULT announced", buf, n, announced, sizeof announced);
    assert_int_equal(proto_decode_instructor(announced, sizeof announced, &m2), 0);
    assert_int_equal(m2.fault, FAULT_LMI_FAIL);
    assert_int_equal(m2.announced, 1);
    assert_int_equal(m2.crane, 0);

    /* 4.9 INSTRUCTOR NEXT_EVENT: session 2, the next timeline mark of any kind. */
    static const uint8_t next[] = {0x43, 0x09, 0x0b, 0x02, 0xff};
    m = (msg_instructor){
        .cmd = ICMD_NEXT_EVENT, .session_id = 2, .crane = -1, .event_type = PROTO_ANY_EVENT};
    n = proto_encode_instructor(buf, sizeof buf, &m);
    assert_bytes("INSTRUCTOR NEXT_EVENT", buf, n, next, sizeof next);
    assert_int_equal(proto_decode_instructor(next, sizeof next, &m2), 0);
    assert_int_equal(m2.cmd, ICMD_NEXT_EVENT);
    assert_int_equal(m2.session_id, 2);
    assert_int_equal(m2.event_type, PROTO_ANY_EVENT);

    /* 4.9 INSTRUCTOR FAULT LMI_DRIFT: session 1, crane 0's LMI reads 25 % high. */
    static const uint8_t drift[] = {0x43, 0x09, 0x05, 0x01, 0x05, 0x00, 0x00, 0x00, 0xc8, 0x41};
    m = (msg_instructor){
        .cmd = ICMD_FAULT, .session_id = 1, .fault = FAULT_LMI_DRIFT, .crane = 0, .value = 25};
    n = proto_encode_instructor(buf, sizeof buf, &m);
    assert_bytes("INSTRUCTOR FAULT LMI_DRIFT", buf, n, drift, sizeof drift);
    assert_int_equal(proto_decode_instructor(drift, sizeof drift, &m2), 0);
    assert_int_equal(m2.fault, FAULT_LMI_DRIFT);
    assert_int_equal(m2.crane, 0);
    assert_near(m2.value, 25, 0);

    /* 4.9 INSTRUCTOR SET_GUST: session 1, turbulence of 1.5 m/s, the default length scale,
     * seed 7; then a discrete gust of 8 m/s rising in 0.5 s, 2 s long. */
    static const uint8_t turb[] = {0x43, 0x09, 0x12, 0x01, 0x00, 0x00, 0x00, 0xc0, 0x3f,
                                   0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x07};
    m = (msg_instructor){.cmd = ICMD_SET_GUST, .session_id = 1, .crane = -1,
                         .gust_kind = PROTO_GUST_TURBULENCE, .gust = {1.5f, 0, 0}, .arg = 7};
    n = proto_encode_instructor(buf, sizeof buf, &m);
    assert_bytes("INSTRUCTOR SET_GUST turbulence", buf, n, turb, sizeof turb);
    assert_int_equal(proto_decode_instructor(turb, sizeof turb, &m2), 0);
    assert_int_equal(m2.gust_kind, PROTO_GUST_TURBULENCE);
    assert_near(m2.gust[0], 1.5, 0);
    assert_int_equal(m2.arg, 7);
    static const uint8_t gust[] = {0x43, 0x09, 0x12, 0x01, 0x01, 0x00, 0x00, 0x00, 0x41,
                                   0x00, 0x00, 0x00, 0x3f, 0x00, 0x00, 0x00, 0x40, 0x00};
    m = (msg_instructor){.cmd = ICMD_SET_GUST, .session_id = 1, .crane = -1,
                         .gust_kind = PROTO_GUST_DISCRETE, .gust = {8, 0.5f, 2}};
    n = proto_encode_instructor(buf, sizeof buf, &m);
    assert_bytes("INSTRUCTOR SET_GUST gust", buf, n, gust, sizeof gust);
    assert_int_equal(proto_decode_instructor(gust, sizeof gust, &m2), 0);
    assert_int_equal(m2.gust_kind, PROTO_GUST_DISCRETE);
    for (int i = 0; i < 3; i++)
        assert_near(m2.gust[i], m.gust[i], 0);

    /* 4.9 INSTRUCTOR OPEN_SESSION "s0.json"; END_SESSION 2. */
    static const uint8_t open[] = {0x43, 0x09, 0x10, 0x00, 0x07, 0x73,
                                   0x30, 0x2e, 0x6a, 0x73, 0x6f, 0x6e};
    m = (msg_instructor){.cmd = ICMD_OPEN_SESSION, .crane = -1, .scenario = "s0.json"};
    n = proto_encode_instructor(buf, sizeof buf, &m);
    assert_bytes("INSTRUCTOR OPEN_SESSION", buf, n, open, sizeof open);
    assert_int_equal(proto_decode_instructor(open, sizeof open, &m2), 0);
    assert_string_equal(m2.scenario, "s0.json");
    static const uint8_t end[] = {0x43, 0x09, 0x14, 0x02};
    m = (msg_instructor){.cmd = ICMD_END_SESSION, .session_id = 2, .crane = -1};
    n = proto_encode_instructor(buf, sizeof buf, &m);
    assert_bytes("INSTRUCTOR END_SESSION", buf, n, end, sizeof end);
    assert_int_equal(proto_decode_instructor(end, sizeof end, &m2), 0);
    assert_int_equal(m2.cmd, ICMD_END_SESSION);
    assert_int_equal(m2.session_id, 2);
    /* A file name that leaves the library is refused on the wire. */
    static const uint8_t up[] = {0x43, 0x09, 0x10, 0x00, 0x05, 0x2e, 0x2e, 0x2f, 0x65, 0x74};
    assert_int_equal(proto_decode_instructor(up, sizeof up, &m2), PROTO_ERANGE);

    /* 4.10 LIST_REQUEST: the two header bytes. */
    static const uint8_t list[] = {0x43, 0x0a};
    n = proto_encode_list_request(buf, sizeof buf);
    assert_bytes("LIST_REQUEST", buf, n, list, sizeof list);
    assert_int_equal(proto_decode_list_request(list, sizeof list), 0);
}

static void test_the_lists_match_the_documented_bytes(void **state)
{
    (void)state;
    uint8_t buf[BUF];
    int n;

    /* 4.11 SESSION_LIST: session 1 "Quick lift", 2 clients, tick 7200, running; session 2
     * "Gantry", no client, tick 300, paused. */
    static const uint8_t sessions[] = {0x43, 0x0b, 0x02, 0x01, 0x0a, 0x51, 0x75, 0x69,
                                       0x63, 0x6b, 0x20, 0x6c, 0x69, 0x66, 0x74, 0x02,
                                       0xa0, 0x38, 0x00, 0x02, 0x06, 0x47, 0x61, 0x6e,
                                       0x74, 0x72, 0x79, 0x00, 0xac, 0x02, 0x01};
    static msg_session_list sl, sl2;
    memset(&sl, 0, sizeof sl);
    sl.n = 2;
    sl.s[0].session_id = 1;
    snprintf(sl.s[0].scenario, sizeof sl.s[0].scenario, "Quick lift");
    sl.s[0].clients = 2;
    sl.s[0].tick = 7200;
    sl.s[1].session_id = 2;
    snprintf(sl.s[1].scenario, sizeof sl.s[1].scenario, "Gantry");
    sl.s[1].tick = 300;
    sl.s[1].paused = 1;
    n = proto_encode_session_list(buf, sizeof buf, &sl);
    assert_bytes("SESSION_LIST", buf, n, sessions, sizeof sessions);
    assert_int_equal(proto_decode_session_list(sessions, sizeof sessions, &sl2), 0);
    assert_int_equal(sl2.n, 2);
    for (int i = 0; i < 2; i++) {
        assert_int_equal(sl2.s[i].session_id, sl.s[i].session_id);
        assert_string_equal(sl2.s[i].scenario, sl.s[i].scenario);
        assert_int_equal(sl2.s[i].clients, sl.s[i].clients);
        assert_int_equal(sl2.s[i].tick, sl.s[i].tick);
        assert_int_equal(sl2.s[i].paused, sl.s[i].paused);
    }

    /* 4.12 ROSTER: client 1 "Ana", operator of crane 0, 12 ms; client 2 "Ben", instructor,
     * 300 ms. */
    static const uint8_t roster[] = {0x43, 0x0c, 0x02, 0x01, 0x01, 0x00, 0x03,
                                     0x41, 0x6e, 0x61, 0x0c, 0x00, 0x02, 0x03,
                                     0xff, 0x03, 0x42, 0x65, 0x6e, 0x2c, 0x01};
    static msg_roster ro, ro2;
    memset(&ro, 0, sizeof ro);
    ro.n = 2;
    ro.c[0].client_id = 1;
    ro.c[0].role = ROLE_OPERATOR;
    ro.c[0].crane = 0;
    snprintf(ro.c[0].name, sizeof ro.c[0].name, "Ana");
    ro.c[0].rtt_ms = 12;
    ro.c[1].client_id = 2;
    ro.c[1].role = ROLE_INSTRUCTOR;
    ro.c[1].crane = -1;
    snprintf(ro.c[1].name, sizeof ro.c[1].name, "Ben");
    ro.c[1].rtt_ms = 300;
    n = proto_encode_roster(buf, sizeof buf, &ro);
    assert_bytes("ROSTER", buf, n, roster, sizeof roster);
    assert_int_equal(proto_decode_roster(roster, sizeof roster, &ro2), 0);
    assert_int_equal(ro2.n, 2);
    for (int i = 0; i < 2; i++) {
        assert_int_equal(ro2.c[i].client_id, ro.c[i].client_id);
        assert_int_equal(ro2.c[i].role, ro.c[i].role);
        assert_int_equal(ro2.c[i].crane, ro.c[i].crane);
        assert_string_equal(ro2.c[i].name, ro.c[i].name);
        assert_int_equal(ro2.c[i].rtt_ms, ro.c[i].rtt_ms);
    }

    /* 4.15 RECORDING_LIST: row 12, "s0 tower lift", started at 1797580800 s, 612.5 s
     * recorded, completed. */
    static const uint8_t recs[] = {0x43, 0x0f, 0x01, 0x0c, 0x0d, 0x73, 0x30, 0x20, 0x74, 0x6f,
                                   0x77, 0x65, 0x72, 0x20, 0x6c, 0x69, 0x66, 0x74, 0x80, 0xd0,
                                   0x93, 0xd9, 0x06, 0x00, 0x20, 0x19, 0x44, 0x01};
    static msg_recording_list rl, rl2;
    memset(&rl, 0, sizeof rl);
    rl.n = 1;
    rl.r[0].id = 12;
    snprintf(rl.r[0].scenario, sizeof rl.r[0].scenario, "s0 tower lift");
    rl.r[0].start_unix_s = 1797580800;
    rl.r[0].duration_s = 612.5f;
    rl.r[0].result = 1;
    n = proto_encode_recording_list(buf, sizeof buf, &rl);
    assert_bytes("RECORDING_LIST", buf, n, recs, sizeof recs);
    assert_int_equal(proto_decode_recording_list(recs, sizeof recs, &rl2), 0);
    assert_int_equal(rl2.n, 1);
    assert_int_equal(rl2.r[0].id, 12);
    assert_string_equal(rl2.r[0].scenario, "s0 tower lift");
    assert_int_equal(rl2.r[0].start_unix_s, 1797580800);
    assert_near(rl2.r[0].duration_s, 612.5, 0);
    assert_int_equal(rl2.r[0].result, 1);

    /* 4.16 SCENARIO_LIST: "s0.json", the scenario "Tower", 1 crane. */
    static const uint8_t scens[] = {0x43, 0x10, 0x01, 0x07, 0x73, 0x30, 0x2e, 0x6a, 0x73,
                                    0x6f, 0x6e, 0x05, 0x54, 0x6f, 0x77, 0x65, 0x72, 0x01};
    static msg_scenario_list scl, scl2;
    memset(&scl, 0, sizeof scl);
    scl.n = 1;
    snprintf(scl.e[0].file, sizeof scl.e[0].file, "s0.json");
    snprintf(scl.e[0].name, sizeof scl.e[0].name, "Tower");
    scl.e[0].n_cranes = 1;
    n = proto_encode_scenario_list(buf, sizeof buf, &scl);
    assert_bytes("SCENARIO_LIST", buf, n, scens, sizeof scens);
    assert_int_equal(proto_decode_scenario_list(scens, sizeof scens, &scl2), 0);
    assert_int_equal(scl2.n, 1);
    assert_string_equal(scl2.e[0].file, "s0.json");
    assert_string_equal(scl2.e[0].name, "Tower");
    assert_int_equal(scl2.e[0].n_cranes, 1);

    /* 4.17 SESSION_INFO: sample_session_info(). */
    static const uint8_t info[] = {0x43, 0x11, 0x03, 0x04, 0x4c, 0x69, 0x66, 0x74, 0x01, 0x00,
                                   0xd8, 0x04, 0x02, 0x01, 0x03, 0x54, 0x43, 0x31, 0x04, 0x31,
                                   0x31, 0x31, 0x31, 0x01, 0x02, 0x00, 0x00, 0x02, 0x01, 0x00,
                                   0x03, 0x41, 0x6e, 0x61};
    msg_session_info si, si2;
    sample_session_info(&si);
    n = proto_encode_session_info(buf, sizeof buf, &si);
    assert_bytes("SESSION_INFO", buf, n, info, sizeof info);
    assert_int_equal(proto_decode_session_info(info, sizeof info, &si2), 0);
    assert_int_equal(si2.session_id, 3);
    assert_string_equal(si2.scenario, "Lift");
    assert_int_equal(si2.state, PROTO_SESSION_PAUSED);
    assert_int_equal(si2.tick, 600);
    assert_int_equal(si2.n_seats, 2);
    assert_string_equal(si2.seat[0].crane, "TC1");
    assert_string_equal(si2.seat[0].code, "1111");
    assert_int_equal(si2.seat[1].role, ROLE_SIGNAL);
    assert_int_equal(si2.seat[1].capacity, 2);
    assert_int_equal(si2.n_holders, 1);
    assert_string_equal(si2.holder[0].name, "Ana");

    /* 4.18 CATCH_UP: sample_catch_up(). 2484 = b4 13, 2458 = 9a 13. */
    static const uint8_t cub[] = {0x43, 0x12, 0xb4, 0x13, 0x03, 0x00, 0x9a, 0x13, 0x06,
                                  0x67, 0x72, 0x6f, 0x75, 0x6e, 0x64, 0x02, 0x01};
    msg_catch_up cu, cu2;
    sample_catch_up(&cu);
    n = proto_encode_catch_up(buf, sizeof buf, &cu);
    assert_bytes("CATCH_UP", buf, n, cub, sizeof cub);
    assert_int_equal(proto_decode_catch_up(cub, sizeof cub, &cu2), 0);
    assert_int_equal(cu2.tick, 2484);
    assert_int_equal(cu2.flags, PROTO_CU_SIGNAL | PROTO_CU_ANSWERED);
    assert_int_equal(cu2.signal, SIG_STOP);
    assert_int_equal(cu2.signal_tick, 2458);
    assert_string_equal(cu2.signaller, "ground");
    assert_int_equal(cu2.n_targets, 2);
    assert_int_equal(cu2.done, 1);
    /* One state, one encoding: a done bit past the targets, an answer without a signal,
     * an unknown flag are refused both ways. */
    uint8_t bad[sizeof cub];
    memcpy(bad, cub, sizeof cub);
    bad[16] = 0x05; /* target 2 of 2 */
    assert_int_equal(proto_decode_catch_up(bad, sizeof bad, &cu2), PROTO_ERANGE);
    memcpy(bad, cub, sizeof cub);
    bad[4] = 0x10;
    assert_int_equal(proto_decode_catch_up(bad, sizeof bad, &cu2), PROTO_ERANGE);
    cu.flags = PROTO_CU_ANSWERED;
    assert_int_equal(proto_encode_catch_up(buf, sizeof buf, &cu), PROTO_EINVAL);
}

/* The state of the full snapshot example of docs/protocol.md 6.1. */
static void documented_state(proto_state *st)
{
    memset(st, 0, sizeof *st);
    st->tick = 100;
    st->step_hz = 120;
    st->n_cranes = 1;
    st->n_axes[0] = 2;
    st->crane[0].q[0] = 15708; /* 1.5708 rad */
    st->crane[0].q[1] = 20000; /* 20 m */
    st->crane[0].capacity_dpct = 553;
    st->n_bodies = 1;
    st->body[0].x[0] = 20000;
    st->body[0].x[2] = 5500;
    st->body[0].v[2] = -600;
    st->n_ropes = 1;
    st->rope[0].tension = 446;
    st->rope[0].length0 = 24500;
}

static void test_snapshots_match_the_documented_bytes(void **state)
{
    (void)state;
    uint8_t buf[BUF];
    msg_snapshot out;
    int n;

    /* 6.1, full: the client's first snapshot (seq 0), tick 100, step_hz 120. */
    static const uint8_t full[] = {0x43, 0x06, 0x00, 0x64, 0x00, 0x78, 0x89, 0x20, 0x8e, 0x5b, 0x1f,
                                   0x10, 0x18, 0x57, 0x40, 0x69, 0x04, 0x07, 0xc6, 0x15, 0x10, 0xbf,
                                   0x2a, 0x5f, 0x13, 0x98, 0xdf, 0x20, 0xba, 0xbf, 0x00};
    proto_state s0, s1;
    documented_state(&s0);
    n = proto_encode_snapshot(buf, sizeof buf, &s0, NULL);
    assert_bytes("SNAPSHOT full", buf, n, full, sizeof full);
    assert_int_equal(proto_decode_snapshot(full, sizeof full, NULL, &out), 0);
    assert_int_equal(out.seq, 0);
    assert_int_equal(out.tick, 100);
    assert_int_equal(out.baseline_tick, 0);
    assert_int_equal(out.state.step_hz, 120);
    assert_states_equal(&out.state, &s0);

    /* 6.1, delta: the second snapshot (seq 1), tick 102 against 100. The axis moved 12 past
     * its prediction (its rate is 0); the body is where its velocity takes it, 5500 +
     * rdiv(-600 x 2, 120) = 5490 mm, so it is not sent; the tension went up by 1. */
    static const uint8_t delta[] = {0x43, 0x06, 0x01, 0x66, 0x02, 0x89,
                                    0x20, 0x8e, 0x01, 0x16, 0x00};
    s1 = s0;
    s1.tick = 102;
    s1.crane[0].q[0] = 15720;
    s1.body[0].x[2] = 5490;
    s1.rope[0].tension = 447;
    n = proto_encode_snapshot(buf, sizeof buf, &s1, &s0);
    proto_snapshot_stamp(buf, n > 0 ? (size_t)n : 0, 1);
    assert_bytes("SNAPSHOT delta", buf, n, delta, sizeof delta);
    assert_int_equal(proto_decode_snapshot(delta, sizeof delta, &s0, &out), 0);
    assert_int_equal(out.seq, 1);
    assert_int_equal(out.tick, 102);
    assert_int_equal(out.baseline_tick, 100);
    assert_int_equal(out.state.step_hz, 120); /* the baseline's */
    assert_int_equal(out.state.body[0].x[2], 5490);
    assert_states_equal(&out.state, &s1);

    /* 6.1, the worked idle delta: tick 102 against 100, one crane of 3 axes, 2 bodies,
     * 2 ropes, nothing changed (the axis moving at 120e-4 rad/s is 2 further on, as
     * predicted), the client's fifth snapshot. */
    static const uint8_t idle[] = {0x43, 0x06, 0x04, 0x66, 0x02, 0x11, 0x31, 0x00};
    proto_state base, cur;
    small_state(&base, 100);
    base.step_hz = 120;
    cur = base;
    cur.tick = 102;
    cur.crane[0].q[0] += 2;
    n = proto_encode_snapshot(buf, sizeof buf, &cur, &base);
    proto_snapshot_stamp(buf, n > 0 ? (size_t)n : 0, 4);
    assert_bytes("SNAPSHOT idle delta", buf, n, idle, sizeof idle);
    assert_int_equal(proto_decode_snapshot(idle, sizeof idle, &base, &out), 0);
    assert_int_equal(out.seq, 4);
    assert_states_equal(&out.state, &cur);
}

/* docs/protocol.md 6.2: the largest snapshots. Every 32-bit value a 5-byte varint (a full
 * snapshot: the value INT32_MIN, zigzag 2^32 - 1; a delta: INT32_MAX to INT32_MIN), every
 * 16-bit one (capacity, q3, wind) a 3-byte one, the flags sent, 4 x 8 axes, 8 bodies, 24
 * ropes: 8,436 bits after the header. A full snapshot's header has a 5-byte tick, a 1-byte
 * back and a 3-byte step_hz (12 bytes, 8,532 bits: 1,067 bytes), a delta's a 5-byte tick
 * and a 5-byte back (13 bytes, 8,540 bits: 1,068 bytes; its baseline is too old for a
 * prediction). */
static void test_the_worst_case_snapshots_are_1067_bytes_full_and_1068_as_a_delta(void **state)
{
    (void)state;
    uint64_t seed = 1;
    uint8_t buf[PROTO_MAX_SNAPSHOT];
    proto_state lo, hi;
    msg_snapshot out;
    max_state(&lo, &seed, -1, UINT32_MAX);
    for (int c = 0; c < SIM_MAX_CRANES; c++)
        lo.crane[c].capacity_dpct = UINT16_MAX; /* max_state's minimum is 0: nothing sent */
    lo.step_hz = UINT16_MAX;
    int n = proto_encode_snapshot(buf, sizeof buf, &lo, NULL);
    assert_int_equal(n, 1067);
    assert_int_equal(proto_decode_snapshot(buf, (size_t)n, NULL, &out), 0);
    assert_states_equal(&out.state, &lo);

    max_state(&hi, &seed, 1, 1);
    for (int c = 0; c < SIM_MAX_CRANES; c++) {
        hi.crane[c].capacity_dpct = 0;
        hi.crane[c].flags = 0;
    }
    hi.paused = 0;
    n = proto_encode_snapshot(buf, sizeof buf, &lo, &hi);
    assert_int_equal(n, 1068);
    assert_int_equal(proto_decode_snapshot(buf, (size_t)n, &hi, &out), 0);
    assert_states_equal(&out.state, &lo);
}

static void test_session_list_and_roster_round_trip(void **state)
{
    (void)state;
    uint8_t buf[8192];
    msg_session_list sl, sl2;
    sample_session_list(&sl);
    int n = proto_encode_session_list(buf, sizeof buf, &sl);
    assert_cmp(n, >, 0);
    assert_int_equal(proto_decode_session_list(buf, (size_t)n, &sl2), 0);
    assert_int_equal(sl2.n, sl.n);
    for (int i = 0; i < sl.n; i++) {
        assert_int_equal(sl2.s[i].session_id, sl.s[i].session_id);
        assert_string_equal(sl2.s[i].scenario, sl.s[i].scenario);
        assert_int_equal(sl2.s[i].clients, sl.s[i].clients);
        assert_int_equal(sl2.s[i].tick, sl.s[i].tick);
        assert_int_equal(sl2.s[i].paused, sl.s[i].paused);
    }
    /* The longest list. */
    sl.n = PROTO_MAX_SESSIONS_LISTED;
    for (int i = 0; i < sl.n; i++) {
        memset(sl.s[i].scenario, 'S', SIM_NAME_LEN - 1);
        sl.s[i].scenario[SIM_NAME_LEN - 1] = '\0';
        sl.s[i].session_id = UINT32_MAX;
        sl.s[i].tick = UINT32_MAX;
    }
    n = proto_encode_session_list(buf, sizeof buf, &sl);
    printf("largest session list: %d bytes\n", n);
    assert_int_equal(n, 3459); /* docs/protocol.md 4.11: 3 + 32 x (5 + 1 + 95 + 1 + 5 + 1) */
    assert_int_equal(proto_decode_session_list(buf, (size_t)n, &sl2), 0);
    assert_string_equal(sl2.s[31].scenario, sl.s[31].scenario);

    msg_roster ro, ro2;
    sample_roster(&ro);
    n = proto_encode_roster(buf, sizeof buf, &ro);
    assert_cmp(n, >, 0);
    assert_int_equal(proto_decode_roster(buf, (size_t)n, &ro2), 0);
    assert_int_equal(ro2.n, ro.n);
    for (int i = 0; i < ro.n; i++) {
        assert_int_equal(ro2.c[i].client_id, ro.c[i].client_id);
        assert_int_equal(ro2.c[i].role, ro.c[i].role);
        assert_int_equal(ro2.c[i].crane, ro.c[i].crane);
        assert_string_equal(ro2.c[i].name, ro.c[i].name);
        assert_int_equal(ro2.c[i].rtt_ms, ro.c[i].rtt_ms);
    }
}

/* The server stamps each client's count into an encoded snapshot; the byte reads back
 * without decoding and with it, and changes nothing else. */
static void test_a_snapshot_carries_the_sequence_byte_the_server_stamps(void **state)
{
    (void)state;
    uint8_t buf[BUF];
    proto_state base, cur;
    msg_snapshot out;
    small_state(&base, 100);
    small_state(&cur, 104);
    cur.crane[0].q[0] += 40;
    for (int delta = 0; delta < 2; delta++) {
        int n = proto_encode_snapshot(buf, sizeof buf, &cur, delta ? &base : NULL);
        assert_cmp(n, >, PROTO_SNAPSHOT_SEQ_OFFSET);
        uint8_t seq = 7;
        assert_int_equal(proto_snapshot_peek(buf, (size_t)n, &seq, NULL), 0);
        assert_int_equal(seq, 0); /* the encoder's */
        proto_snapshot_stamp(buf, (size_t)n, 201);
        assert_int_equal(proto_snapshot_peek(buf, (size_t)n, &seq, NULL), 0);
        assert_int_equal(seq, 201);
        assert_int_equal(proto_decode_snapshot(buf, (size_t)n, delta ? &base : NULL, &out), 0);
        assert_int_equal(out.seq, 201);
        assert_int_equal(out.tick, 104);
        assert_states_equal(&out.state, &cur);
    }
    /* too short to hold it: nothing written, and a header-only buffer is refused */
    proto_snapshot_stamp(buf, PROTO_SNAPSHOT_SEQ_OFFSET, 9);
    uint8_t seq;
    assert_cmp(proto_snapshot_peek(buf, PROTO_SNAPSHOT_SEQ_OFFSET, &seq, NULL), <, 0);
}

static void test_snapshots_round_trip_full_and_delta(void **state)
{
    (void)state;
    uint8_t buf[BUF];
    proto_state base, cur;
    msg_snapshot out;
    small_state(&base, 100);
    small_state(&cur, 103);
    cur.crane[0].q[0] += 40;
    cur.crane[0].flags = PROTO_CF_CUTOUT | PROTO_CF_NO_OPERATOR;
    cur.body[1].q_big = 2;
    cur.paused = 1;
    int n = proto_encode_snapshot(buf, sizeof buf, &cur, NULL);
    assert_cmp(n, >, 0);
    uint32_t bt = 99;
    assert_int_equal(proto_snapshot_baseline(buf, (size_t)n, &bt), 0);
    assert_int_equal(bt, 0);
    assert_int_equal(proto_decode_snapshot(buf, (size_t)n, NULL, &out), 0);
    assert_int_equal(out.tick, 103);
    assert_int_equal(out.baseline_tick, 0);
    assert_states_equal(&out.state, &cur);

    n = proto_encode_snapshot(buf, sizeof buf, &cur, &base);
    assert_cmp(n, >, 0);
    assert_int_equal(proto_snapshot_baseline(buf, (size_t)n, &bt), 0);
    assert_int_equal(bt, 100);
    assert_int_equal(proto_decode_snapshot(buf, (size_t)n, &base, &out), 0);
    assert_int_equal(out.baseline_tick, 100);
    assert_states_equal(&out.state, &cur);

    /* The output may be the very snapshot that holds the baseline. */
    msg_snapshot alias;
    alias.state = base;
    assert_int_equal(proto_decode_snapshot(buf, (size_t)n, &alias.state, &alias), 0);
    assert_states_equal(&alias.state, &cur);

    /* Baselines: missing, wrong tick, different counts. */
    assert_int_equal(proto_decode_snapshot(buf, (size_t)n, NULL, &out), PROTO_EBASELINE);
    proto_state other = base;
    other.tick = 101;
    assert_int_equal(proto_decode_snapshot(buf, (size_t)n, &other, &out), PROTO_EBASELINE);
    other = base;
    other.n_ropes = 3;
    assert_int_equal(proto_decode_snapshot(buf, (size_t)n, &other, &out), PROTO_EBASELINE);
    other = base;
    other.n_axes[0] = 2;
    assert_int_equal(proto_decode_snapshot(buf, (size_t)n, &other, &out), PROTO_EBASELINE);
    assert_int_equal(proto_encode_snapshot(buf, sizeof buf, &cur, &other), PROTO_EBASELINE);
    /* A baseline must be older than the snapshot. */
    other = base;
    other.tick = 103;
    assert_int_equal(proto_encode_snapshot(buf, sizeof buf, &cur, &other), PROTO_EINVAL);
    /* A baseline of tick 0 means a full snapshot. */
    other = base;
    other.tick = 0;
    n = proto_encode_snapshot(buf, sizeof buf, &cur, &other);
    assert_int_equal(proto_snapshot_baseline(buf, (size_t)n, &bt), 0);
    assert_int_equal(bt, 0);
}

/* ------------------------------------------------------------------------------------------
 * Refusals
 */
/* The delta of a body position and an axis position is against the baseline moved on by
 * its rate over the ticks between (docs/protocol.md 6.1): x + v * back / step_hz, rounded
 * half away from zero. A state that moved exactly so encodes as "nothing changed". */
static void test_positions_are_sent_against_their_prediction_from_the_rates(void **state)
{
    (void)state;
    uint8_t buf[BUF], idle_buf[BUF];
    proto_state base, cur, still;
    msg_snapshot out;
    small_state(&base, 100);
    base.step_hz = 120;
    for (int b = 0; b < base.n_bodies; b++)
        for (int i = 0; i < 3; i++)
            base.body[b].v[i] = 0;
    for (int a = 0; a < base.n_axes[0]; a++)
        base.crane[0].qd[a] = 0;
    /* Rates whose travel over 12 ticks at 120 Hz (0.1 s) is known by hand: 1000 mm/s ->
     * 100 mm, -250 -> -25, 7 -> 0.7 -> 1, -5 -> -0.5 -> -1 (half away from zero),
     * 4 -> 0.4 -> 0; axis 1e-4 rad/s units: 3000 -> 300, -45 -> -4.5 -> -5. */
    const int32_t v[3] = {1000, -250, 7}, v2[3] = {-5, 4, 0}, moved[3] = {100, -25, 1},
                  moved2[3] = {-1, 0, 0};
    for (int i = 0; i < 3; i++) {
        base.body[0].v[i] = v[i];
        base.body[1].v[i] = v2[i];
    }
    base.crane[0].qd[0] = 3000;
    base.crane[0].qd[1] = -45;
    still = base;
    still.tick = 112;
    int idle = proto_encode_snapshot(idle_buf, sizeof idle_buf, &still, &base);
    cur = base;
    cur.tick = 112;
    for (int i = 0; i < 3; i++) {
        cur.body[0].x[i] += moved[i];
        cur.body[1].x[i] += moved2[i];
    }
    cur.crane[0].q[0] += 300;
    cur.crane[0].q[1] -= 5;
    int n = proto_encode_snapshot(buf, sizeof buf, &cur, &base);
    assert_cmp(n, >, 0);
    assert_cmp(idle, >, 0);
    /* The moved state is what the rates predict: as small as a delta can be, the size a
     * state that stood still (the residual of every position then) cannot reach. */
    assert_int_equal(proto_decode_snapshot(buf, (size_t)n, &base, &out), 0);
    assert_states_equal(&out.state, &cur);
    assert_int_equal(out.state.step_hz, 120);
    assert_int_equal(proto_decode_snapshot(idle_buf, (size_t)idle, &base, &out), 0);
    assert_states_equal(&out.state, &still);
    /* Bit count of the predicted delta: header (magic, type, seq, tick 112 = 1 byte, back 12
     * = 1 byte), then
     * 3+4+5 count bits, n_axes[0] x 4 bits, and one "changed" bit each for the globals,
     * the crane, the bodies and the ropes, all 0. */
    size_t bits = 12 + 4u * base.n_cranes + 1 + base.n_cranes + base.n_bodies + base.n_ropes;
    assert_int_equal(n, 5 + (int)((bits + 7) / 8));
    assert_cmp(idle, >, n); /* standing still is now the surprise */
    /* Without a rate of ticks there is no prediction: the same state costs the moves. */
    base.step_hz = 0;
    int n0 = proto_encode_snapshot(buf, sizeof buf, &cur, &base);
    assert_cmp(n0, >, n);
    assert_int_equal(proto_decode_snapshot(buf, (size_t)n0, &base, &out), 0);
    assert_states_equal(&out.state, &cur);
    /* A full snapshot carries step_hz; a delta inherits it from its baseline. */
    base.step_hz = 120;
    n = proto_encode_snapshot(buf, sizeof buf, &base, NULL);
    assert_int_equal(proto_decode_snapshot(buf, (size_t)n, NULL, &out), 0);
    assert_int_equal(out.state.step_hz, 120);
}

static void test_every_decoder_refuses_every_truncation(void **state)
{
    (void)state;
    sample *sm = calloc(N_SAMPLES, sizeof *sm);
    assert_non_null(sm);
    make_samples(sm);
    for (int i = 0; i < N_SAMPLES; i++) {
        assert_int_equal(sm[i].decode(sm[i].buf, (size_t)sm[i].len), 0);
        for (int len = 0; len < sm[i].len; len++) {
            /* A copy of exactly `len` bytes, so ASan catches any read past it. */
            uint8_t *copy = malloc(len ? (size_t)len : 1);
            assert_non_null(copy);
            memcpy(copy, sm[i].buf, (size_t)len);
            int rc = sm[i].decode(copy, (size_t)len);
            if (rc >= 0)
                print_error("%s truncated to %d of %d bytes decoded\n", sm[i].name, len, sm[i].len);
            assert_cmp(rc, <, 0);
            free(copy);
        }
        assert_cmp(sm[i].decode(NULL, 0), <, 0);
    }
    free(sm);
}

static void test_every_decoder_refuses_a_wrong_magic_a_wrong_type_and_trailing_bytes(void **state)
{
    (void)state;
    sample *sm = calloc(N_SAMPLES, sizeof *sm);
    assert_non_null(sm);
    make_samples(sm);
    for (int i = 0; i < N_SAMPLES; i++) {
        uint8_t b[BUF + 2];
        size_t n = (size_t)sm[i].len;
        memcpy(b, sm[i].buf, n);
        assert_int_equal(proto_peek_type(b, n), b[1]);
        b[0] = 'X';
        assert_int_equal(sm[i].decode(b, n), PROTO_EMAGIC);
        assert_int_equal(proto_peek_type(b, n), PROTO_EMAGIC);
        b[0] = PROTO_MAGIC;
        uint8_t t = b[1];
        b[1] = (uint8_t)(t == MSG_ACK ? MSG_HELLO : MSG_ACK);
        assert_int_equal(sm[i].decode(b, n), PROTO_ETYPE);
        b[1] = 200;
        assert_int_equal(sm[i].decode(b, n), PROTO_ETYPE);
        assert_int_equal(proto_peek_type(b, n), PROTO_ETYPE);
        b[1] = t;
        b[n] = 0;
        b[n + 1] = 0;
        /* SIGNAL's one optional byte (the crane it is to, 4.8) is not trailing; two are. */
        size_t extra = strcmp(sm[i].name, "signal") == 0 ? 2 : 1;
        int rc = sm[i].decode(b, n + extra);
        if (rc != PROTO_ETRAILING)
            print_error("%s with a trailing byte: %s\n", sm[i].name, proto_strerror(rc));
        assert_int_equal(rc, PROTO_ETRAILING);
    }
    free(sm);
}

static void test_out_of_range_counts_and_fields_are_refused(void **state)
{
    (void)state;
    uint8_t buf[BUF];
    int n;

    /* input: ack(1 byte at 2..3, 9000 takes two) n_axes at 4, n_frames at 5 */
    msg_input in = sample_input(), in2;
    n = proto_encode_input(buf, sizeof buf, &in);
    assert_int_equal(buf[4], 3);
    buf[4] = SIM_MAX_AXES + 1;
    assert_int_equal(proto_decode_input(buf, (size_t)n, &in2), PROTO_ERANGE);
    buf[4] = 3;
    buf[5] = 0;
    assert_int_equal(proto_decode_input(buf, (size_t)n, &in2), PROTO_ERANGE);
    buf[5] = PROTO_INPUT_REDUNDANCY + 1;
    assert_int_equal(proto_decode_input(buf, (size_t)n, &in2), PROTO_ERANGE);
    buf[5] = PROTO_INPUT_TICKED; /* ticked, but no frames */
    assert_int_equal(proto_decode_input(buf, (size_t)n, &in2), PROTO_ERANGE);
    buf[5] = PROTO_INPUT_TICKED | (PROTO_INPUT_REDUNDANCY + 1);
    assert_int_equal(proto_decode_input(buf, (size_t)n, &in2), PROTO_ERANGE);
    buf[5] = 0x40 | 3; /* bits 4-6 are no flag */
    assert_int_equal(proto_decode_input(buf, (size_t)n, &in2), PROTO_ERANGE);
    buf[5] = 3;
    /* Ticked: an older frame's tick may not fall below 0 (frame 1's tick 3 below a frame 0
     * meant for tick 2). Frame 1 starts after frame 0's seq, tick, 3 levers and switches. */
    {
        msg_input t = {.ack_tick = 1, .n_axes = 1, .n_frames = 2, .ticked = 1};
        t.frames[0] = (proto_input_frame){.seq = 2, .tick = 2};
        t.frames[1] = (proto_input_frame){.seq = 1, .tick = 0};
        n = proto_encode_input(buf, sizeof buf, &t);
        int gap_at = 2 + 1 + 1 + 1 + 1 + 1 + 2 + 1 + 1; /* ..., frame 1's seq gap, tick gap */
        assert_int_equal(buf[gap_at], 2);
        assert_int_equal(proto_decode_input(buf, (size_t)n, &in2), 0);
        buf[gap_at] = 3;
        assert_int_equal(proto_decode_input(buf, (size_t)n, &in2), PROTO_ERANGE);
    }
    in.n_axes = SIM_MAX_AXES + 1;
    assert_int_equal(proto_encode_input(buf, sizeof buf, &in), PROTO_EINVAL);
    in = sample_input();
    in.frames[0].lever[0] = -32768;
    assert_int_equal(proto_encode_input(buf, sizeof buf, &in), PROTO_EINVAL);
    /* Switches: an unknown bit (0x80) and heave mode 3 are refused both ways; frame 0's
     * switches are its last byte before frame 1's gap (3 levers of 2 bytes after seq). */
    in = sample_input();
    n = proto_encode_input(buf, sizeof buf, &in);
    int sw_at = 2 + 2 + 1 + 1 + 2 + 3 * 2; /* magic type, ack 9000, n_axes, n_frames, seq 500 */
    assert_int_equal(buf[sw_at], SIM_SW_HALT);
    buf[sw_at] = 0x80;
    assert_int_equal(proto_decode_input(buf, (size_t)n, &in2), PROTO_ERANGE);
    buf[sw_at] = SIM_SW_HEAVE_MASK;
    assert_int_equal(proto_decode_input(buf, (size_t)n, &in2), PROTO_ERANGE);
    buf[sw_at] = (uint8_t)SIM_SW_KNOWN & ~(uint8_t)(1u << SIM_SW_HEAVE_SHIFT);
    assert_int_equal(proto_decode_input(buf, (size_t)n, &in2), 0);
    in.frames[1].switches = 0x80;
    assert_int_equal(proto_encode_input(buf, sizeof buf, &in), PROTO_EINVAL);
    in.frames[1].switches = SIM_SW_HEAVE_MASK;
    assert_int_equal(proto_encode_input(buf, sizeof buf, &in), PROTO_EINVAL);

    /* session list and roster: n at 2 */
    msg_session_list sl;
    sample_session_list(&sl);
    n = proto_encode_session_list(buf, sizeof buf, &sl);
    buf[2] = PROTO_MAX_SESSIONS_LISTED + 1;
    assert_int_equal(proto_decode_session_list(buf, (size_t)n, &sl), PROTO_ERANGE);
    msg_roster ro;
    sample_roster(&ro);
    n = proto_encode_roster(buf, sizeof buf, &ro);
    buf[2] = PROTO_MAX_ROSTER + 1;
    assert_int_equal(proto_decode_roster(buf, (size_t)n, &ro), PROTO_ERANGE);
    sample_roster(&ro);
    ro.c[1].role = 9;
    assert_int_equal(proto_encode_roster(buf, sizeof buf, &ro), PROTO_EINVAL);

    /* event type, signal number */
    msg_event ev = sample_event(), ev2;
    ev.type = EV__COUNT;
    assert_int_equal(proto_encode_event(buf, sizeof buf, &ev), PROTO_EINVAL);
    ev = sample_event();
    n = proto_encode_event(buf, sizeof buf, &ev);
    buf[5] = 20; /* seq 17 at 2, tick 4242 at 3..4: type at 5 */
    assert_int_equal(proto_decode_event(buf, (size_t)n, &ev2), PROTO_ERANGE);
    msg_signal sg = {.signal = SIG__COUNT};
    assert_int_equal(proto_encode_signal(buf, sizeof buf, &sg), PROTO_EINVAL);
    const uint8_t bad_signal[] = {PROTO_MAGIC, MSG_SIGNAL, 99, 0};
    assert_int_equal(proto_decode_signal(bad_signal, sizeof bad_signal, &sg), PROTO_ERANGE);
    const uint8_t bad_slowly[] = {PROTO_MAGIC, MSG_SIGNAL, SIG_HOIST, 2};
    assert_int_equal(proto_decode_signal(bad_slowly, sizeof bad_slowly, &sg), PROTO_ERANGE);

    /* instructor wind: finite, speed 0..100, gust period >= 0; cmd at 2, session at 3 */
    msg_instructor iw = sample_wind(), iw2;
    const float bad[][4] = {{NAN, 0, 0, 0}, {101, 0, 0, 0}, {-1, 0, 0, 0},  {10, INFINITY, 0, 0},
                            {10, 0, 0, -1}, {10, 0, -2, 5}, {10, 0, 0, NAN}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        n = proto_encode_instructor(buf, sizeof buf, &iw);
        memcpy(buf + 4, bad[i], sizeof bad[i]); /* little-endian host, as the wire */
        assert_int_equal(proto_decode_instructor(buf, (size_t)n, &iw2), PROTO_ERANGE);
        msg_instructor m = iw;
        memcpy(m.wind, bad[i], sizeof m.wind);
        assert_int_equal(proto_encode_instructor(buf, sizeof buf, &m), PROTO_EINVAL);
    }
    const uint8_t bad_cmd[] = {PROTO_MAGIC, MSG_INSTRUCTOR, 0, 1};
    assert_int_equal(proto_decode_instructor(bad_cmd, sizeof bad_cmd, &iw2), PROTO_ERANGE);
    const uint8_t bad_fault[] = {PROTO_MAGIC, MSG_INSTRUCTOR, ICMD_FAULT, 1, 9, 0};
    assert_int_equal(proto_decode_instructor(bad_fault, sizeof bad_fault, &iw2), PROTO_ERANGE);
    const uint8_t bad_crane[] = {PROTO_MAGIC, MSG_INSTRUCTOR, ICMD_FAULT, 1, FAULT_LMI_FAIL, 4};
    assert_int_equal(proto_decode_instructor(bad_crane, sizeof bad_crane, &iw2), PROTO_ERANGE);

    /* welcome: role at 6, crane at 7, tick_hz at 12 */
    msg_welcome w = sample_welcome(), w2;
    n = proto_encode_welcome(buf, sizeof buf, &w);
    buf[6] = 9;
    assert_int_equal(proto_decode_welcome(buf, (size_t)n, &w2), PROTO_ERANGE);
    buf[6] = ROLE_OPERATOR;
    buf[7] = SIM_MAX_CRANES;
    assert_int_equal(proto_decode_welcome(buf, (size_t)n, &w2), PROTO_ERANGE);
    buf[7] = 0;
    buf[12] = buf[13] = 0;
    assert_int_equal(proto_decode_welcome(buf, (size_t)n, &w2), PROTO_ERANGE);
    w.dt = NAN;
    assert_int_equal(proto_encode_welcome(buf, sizeof buf, &w), PROTO_EINVAL);
    /* A scenario length past the end of the datagram. */
    w = sample_welcome();
    n = proto_encode_welcome(buf, sizeof buf, &w);
    buf[28] = 0x7f;
    assert_cmp(proto_decode_welcome(buf, (size_t)n, &w2), <, 0);

    /* snapshot counts */
    proto_writer wr;
    msg_snapshot out;
    const struct {
        unsigned nc, nb, nr, na;
    } counts[] = {{5, 1, 1, 1}, {1, 9, 1, 1}, {1, 1, 25, 1}, {1, 1, 1, 9}};
    for (size_t i = 0; i < sizeof counts / sizeof counts[0]; i++) {
        proto_writer_init(&wr, buf, sizeof buf);
        proto_write_bits(&wr, PROTO_MAGIC, 8);
        proto_write_bits(&wr, MSG_SNAPSHOT, 8);
        proto_write_bits(&wr, 0, 8); /* seq */
        proto_write_varint(&wr, 5);
        proto_write_varint(&wr, 0);
        proto_write_varint(&wr, 120); /* step_hz, in a full snapshot */
        proto_write_bits(&wr, counts[i].nc, 3);
        proto_write_bits(&wr, counts[i].nb, 4);
        proto_write_bits(&wr, counts[i].nr, 5);
        for (unsigned c = 0; c < counts[i].nc; c++)
            proto_write_bits(&wr, counts[i].na, 4);
        proto_write_bits(&wr, 0, 32); /* nothing changed */
        proto_write_bits(&wr, 0, 32);
        assert_int_equal(proto_decode_snapshot(buf, proto_writer_bytes(&wr), NULL, &out),
                         PROTO_ERANGE);
    }
    /* A baseline at or before tick 0. */
    proto_writer_init(&wr, buf, sizeof buf);
    proto_write_bits(&wr, PROTO_MAGIC, 8);
    proto_write_bits(&wr, MSG_SNAPSHOT, 8);
    proto_write_bits(&wr, 0, 8); /* seq */
    proto_write_varint(&wr, 5);
    proto_write_varint(&wr, 5);
    uint32_t bt;
    assert_int_equal(proto_snapshot_baseline(buf, proto_writer_bytes(&wr), &bt), PROTO_ERANGE);
    /* Values past their ranges in the encoder. */
    proto_state st;
    small_state(&st, 5);
    st.body[0].q3[1] = -32768;
    assert_int_equal(proto_encode_snapshot(buf, sizeof buf, &st, NULL), PROTO_EINVAL);
    small_state(&st, 5);
    st.crane[0].flags = 0x10;
    assert_int_equal(proto_encode_snapshot(buf, sizeof buf, &st, NULL), PROTO_EINVAL);
    small_state(&st, 5);
    st.n_bodies = SIM_MAX_BODIES + 1;
    assert_int_equal(proto_encode_snapshot(buf, sizeof buf, &st, NULL), PROTO_EINVAL);
}

static void test_encoders_report_a_buffer_too_small_and_write_nothing_past_it(void **state)
{
    (void)state;
    sample *sm = calloc(N_SAMPLES, sizeof *sm);
    assert_non_null(sm);
    make_samples(sm);
    uint8_t buf[BUF];
    msg_hello h = sample_hello();
    for (size_t cap = 0; cap < (size_t)sm[0].len; cap++) {
        memset(buf, 0xa5, sizeof buf);
        assert_int_equal(proto_encode_hello(buf, cap, &h), PROTO_ENOSPACE);
        for (size_t i = cap; i < 64; i++)
            assert_int_equal(buf[i], 0xa5);
    }
    msg_welcome w = sample_welcome();
    assert_int_equal(proto_encode_welcome(buf, 20, &w), PROTO_ENOSPACE);
    proto_state st;
    small_state(&st, 9);
    int full = proto_encode_snapshot(buf, sizeof buf, &st, NULL);
    assert_cmp(full, >, 0);
    for (size_t cap = 0; cap < (size_t)full; cap++) {
        memset(buf, 0xa5, sizeof buf);
        assert_int_equal(proto_encode_snapshot(buf, cap, &st, NULL), PROTO_ENOSPACE);
        for (size_t i = cap; i < 256; i++)
            assert_int_equal(buf[i], 0xa5);
    }
    free(sm);
}

/* ------------------------------------------------------------------------------------------
 * Quantisation
 */
static scenario *mixed_scenario(void)
{
    scenario *s = calloc(1, sizeof *s);
    assert_non_null(s);
    s->n_cranes = 2;
    const axis_kind kinds[2][5] = {
        {AXIS_PRISMATIC, AXIS_REVOLUTE, AXIS_PRISMATIC, AXIS_HOIST, AXIS_ROTATOR},
        {AXIS_REVOLUTE, AXIS_REVOLUTE, AXIS_HOIST, AXIS_HOIST, AXIS_ROTATOR}};
    for (int c = 0; c < 2; c++) {
        s->cranes[c].n_axes = 5;
        for (int a = 0; a < 5; a++)
            s->cranes[c].axes[a].kind = kinds[c][a];
    }
    s->n_bodies = 3;
    s->n_ropes = 4;
    return s;
}

static int is_angle(const scenario *s, int c, int a)
{
    axis_kind k = s->cranes[c].axes[a].kind;
    return k == AXIS_REVOLUTE || k == AXIS_ROTATOR;
}

/* Per-component quaternion error after renormalising and aligning the sign. */
static double quat_error(quat a, quat b)
{
    double na = sqrt(a.w * a.w + a.x * a.x + a.y * a.y + a.z * a.z);
    double dot = a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z;
    double sg = dot < 0 ? -1.0 : 1.0;
    double e = fabs(a.w / na - sg * b.w);
    e = fmax(e, fabs(a.x / na - sg * b.x));
    e = fmax(e, fabs(a.y / na - sg * b.y));
    return fmax(e, fabs(a.z / na - sg * b.z));
}

/* Checks a view of the quantised world against the world, within the stated bounds. */
static void check_view(const scenario *s, const world_state *ws, const proto_view *v,
                       double *worst_pos, double *worst_ang, double *worst_quat)
{
    const double eps = 1e-9;
    for (int c = 0; c < s->n_cranes; c++)
        for (int a = 0; a < s->cranes[c].n_axes; a++) {
            double bound = is_angle(s, c, a) ? 0.5e-4 : 0.5e-3;
            double e = fabs(v->q[c][a] - ws->crane[c].q[a]);
            double ed = fabs(v->qd[c][a] - ws->crane[c].qd[a]);
            if (e > bound + eps || ed > bound + eps)
                print_error("crane %d axis %d: error %g, rate error %g\n", c, a, e, ed);
            assert_near(v->q[c][a], ws->crane[c].q[a], bound + eps);
            assert_near(v->qd[c][a], ws->crane[c].qd[a], bound + eps);
            if (is_angle(s, c, a))
                *worst_ang = fmax(*worst_ang, e);
            else
                *worst_pos = fmax(*worst_pos, e);
        }
    for (int b = 0; b < s->n_bodies; b++) {
        const body_state *bs = &ws->body[b];
        const double ex[3] = {v->x[b].x - bs->x.x, v->x[b].y - bs->x.y, v->x[b].z - bs->x.z};
        const double ev[3] = {v->v[b].x - bs->v.x, v->v[b].y - bs->v.y, v->v[b].z - bs->v.z};
        const double ew[3] = {v->w[b].x - bs->w.x, v->w[b].y - bs->w.y, v->w[b].z - bs->w.z};
        for (int k = 0; k < 3; k++) {
            assert_near(ex[k], 0, 0.5e-3 + eps);
            assert_near(ev[k], 0, 0.5e-3 + eps);
            assert_near(ew[k], 0, 0.5e-3 + eps);
            *worst_pos = fmax(*worst_pos, fabs(ex[k]));
        }
        double eq = quat_error(bs->q, v->q_body[b]);
        if (eq > 1e-4)
            print_error("body %d: quaternion error %g\n", b, eq);
        assert_cmp(eq, <=, 1e-4);
        *worst_quat = fmax(*worst_quat, eq);
    }
    for (int r = 0; r < s->n_ropes; r++) {
        assert_near(v->tension_n[r], ws->rope[r].tension_n, 50.0 + 1e-6);
        assert_near(v->length0_m[r], ws->rope[r].length0_m, 0.5e-3 + eps);
    }
    for (int c = 0; c < s->n_cranes; c++)
        if (ws->crane[c].capacity_pct <= 6553.5) /* above it saturates */
            assert_near(v->capacity_pct[c], ws->crane[c].capacity_pct, 0.05 + 1e-9);
}

static void test_quantisation_stays_within_its_stated_bounds(void **state)
{
    (void)state;
    scenario *s = mixed_scenario();
    world_state *ws = calloc(1, sizeof *ws);
    proto_state st;
    proto_view v;
    assert_non_null(ws);
    uint64_t seed = 12345;
    double wp = 0, wa = 0, wq = 0;
    for (int trial = 0; trial < 2000; trial++) {
        memset(ws, 0, sizeof *ws);
        ws->tick = (uint64_t)trial + 1;
        for (int c = 0; c < 2; c++) {
            for (int a = 0; a < 5; a++) {
                ws->crane[c].q[a] = (rng_unit(&seed) - 0.5) * (is_angle(s, c, a) ? 40.0 : 400.0);
                ws->crane[c].qd[a] = (rng_unit(&seed) - 0.5) * 4.0;
            }
            ws->crane[c].capacity_pct = rng_unit(&seed) * 150.0;
        }
        for (int b = 0; b < 3; b++) {
            body_state *bs = &ws->body[b];
            bs->x = v3((rng_unit(&seed) - 0.5) * 2000, (rng_unit(&seed) - 0.5) * 2000,
                       rng_unit(&seed) * 300);
            bs->v = v3(rng_unit(&seed) - 0.5, rng_unit(&seed) - 0.5, rng_unit(&seed) - 0.5);
            bs->w = v3(rng_unit(&seed) - 0.5, rng_unit(&seed) - 0.5, rng_unit(&seed) - 0.5);
            quat q = {rng_unit(&seed) - 0.5, rng_unit(&seed) - 0.5, rng_unit(&seed) - 0.5,
                      rng_unit(&seed) - 0.5};
            if (trial % 7 == 0) /* near the axes, where the largest component changes */
                q = (quat){1.0, 1e-3 * (rng_unit(&seed) - 0.5), 0, 0};
            bs->q = q;
        }
        for (int r = 0; r < 4; r++) {
            ws->rope[r].tension_n = rng_unit(&seed) * 1e6;
            ws->rope[r].length0_m = rng_unit(&seed) * 200;
        }
        ws->wind.speed_mps = rng_unit(&seed) * 50;
        ws->wind.direction_rad = (rng_unit(&seed) - 0.5) * 20;
        proto_state_from_world(&st, s, ws, NULL);
        proto_state_to_view(&st, s, &v);
        check_view(s, ws, &v, &wp, &wa, &wq);
        assert_near(v.wind_mps, ws->wind.speed_mps, 0.05 + 1e-9);
        double dd = remainder(v.wind_dir_rad - ws->wind.direction_rad, 2 * M_PI);
        assert_near(dd, 0, 0.005 * M_PI / 180 + 1e-9);
    }
    printf("worst errors over 2000 random states: position %.3g m, angle %.3g rad, "
           "quaternion component %.3g\n",
           wp, wa, wq);
    free(ws);
    free(s);
}

static void test_huge_and_non_finite_values_saturate(void **state)
{
    (void)state;
    scenario *s = mixed_scenario();
    world_state *ws = calloc(1, sizeof *ws);
    assert_non_null(ws);
    proto_state st;
    ws->crane[0].q[0] = 1e300;  /* prismatic */
    ws->crane[0].q[1] = -1e300; /* revolute */
    ws->crane[0].qd[0] = NAN;
    ws->crane[0].capacity_pct = -5;
    ws->crane[1].capacity_pct = 1e9;
    ws->body[0].x = v3(1e12, -1e12, INFINITY);
    ws->body[0].q = (quat){0, 0, 0, 0};
    ws->body[1].q = (quat){NAN, 0, 0, 0};
    ws->body[2].q = (quat){-0.1, 0.2, -0.9, 0.3};
    ws->rope[0].tension_n = 1e20;
    ws->wind.speed_mps = 1e6;
    ws->wind.direction_rad = NAN;
    const uint32_t extra[SIM_MAX_CRANES] = {PROTO_CF_NO_OPERATOR, 0xffffffffu, 0, 0};
    proto_state_from_world(&st, s, ws, extra);
    assert_int_equal(st.crane[0].q[0], INT32_MAX);
    assert_int_equal(st.crane[0].q[1], INT32_MIN);
    assert_int_equal(st.crane[0].qd[0], 0);
    assert_int_equal(st.crane[0].capacity_dpct, 0);
    assert_int_equal(st.crane[1].capacity_dpct, UINT16_MAX);
    assert_int_equal(st.crane[0].flags, PROTO_CF_NO_OPERATOR);
    assert_int_equal(st.crane[1].flags, 0xf);
    assert_int_equal(st.body[0].x[0], INT32_MAX);
    assert_int_equal(st.body[0].x[1], INT32_MIN);
    assert_int_equal(st.body[0].x[2], INT32_MAX);
    assert_int_equal(st.body[0].q_big, 0); /* degenerate quaternion: identity */
    assert_int_equal(st.body[0].q3[0], 0);
    assert_int_equal(st.body[1].q_big, 0);
    assert_int_equal(st.body[2].q_big, 2); /* y is the largest; sign flipped so it is positive */
    assert_cmp(st.body[2].q3[0], >, 0);    /* -w * -1 */
    assert_int_equal(st.rope[0].tension, INT32_MAX);
    assert_int_equal(st.wind_dmps, INT16_MAX);
    assert_int_equal(st.wind_dir_cdeg, 0);
    /* Whatever from_world makes, the encoder takes. */
    uint8_t buf[PROTO_MAX_SNAPSHOT];
    assert_cmp(proto_encode_snapshot(buf, sizeof buf, &st, NULL), >, 0);
    free(ws);
    free(s);
}

/* ------------------------------------------------------------------------------------------
 * Deltas, real worlds, sizes
 */
static void test_a_delta_decodes_to_the_same_state_as_a_full_snapshot(void **state)
{
    (void)state;
    uint64_t seed = 99;
    uint8_t buf[PROTO_MAX_SNAPSHOT];
    proto_state base, cur;
    msg_snapshot full, delta;
    for (int trial = 0; trial < 500; trial++) {
        max_state(&base, &seed, 0, 1000);
        base.n_cranes = (uint8_t)(rng_next(&seed) % (SIM_MAX_CRANES + 1));
        base.n_bodies = (uint8_t)(rng_next(&seed) % (SIM_MAX_BODIES + 1));
        base.n_ropes = (uint8_t)(rng_next(&seed) % (SIM_MAX_ROPES + 1));
        for (int c = 0; c < base.n_cranes; c++)
            base.n_axes[c] = (uint8_t)(rng_next(&seed) % (SIM_MAX_AXES + 1));
        cur = base;
        cur.tick = 1000 + 1 + (uint32_t)(rng_next(&seed) % 100);
        /* Change a few values by small and large amounts. */
        int changes = (int)(rng_next(&seed) % 12);
        for (int k = 0; k < changes; k++) {
            int32_t d = (int32_t)(rng_next(&seed) % 2 ? (int)(rng_next(&seed) % 200) - 100
                                                      : rng_i32(&seed));
            switch (rng_next(&seed) % 5) {
            case 0:
                if (cur.n_cranes)
                    cur.crane[0].q[0] = (int32_t)((uint32_t)cur.crane[0].q[0] + (uint32_t)d);
                break;
            case 1:
                if (cur.n_bodies)
                    cur.body[cur.n_bodies - 1].x[1] =
                        (int32_t)((uint32_t)cur.body[cur.n_bodies - 1].x[1] + (uint32_t)d);
                break;
            case 2:
                if (cur.n_bodies)
                    cur.body[0].q_big = (uint8_t)((cur.body[0].q_big + 1) & 3);
                break;
            case 3:
                if (cur.n_ropes)
                    cur.rope[cur.n_ropes - 1].tension = d;
                break;
            default:
                cur.paused = (uint8_t)!cur.paused;
                cur.wind_dmps = (int16_t)d;
                break;
            }
        }
        int nf = proto_encode_snapshot(buf, sizeof buf, &cur, NULL);
        assert_cmp(nf, >, 0);
        assert_int_equal(proto_decode_snapshot(buf, (size_t)nf, NULL, &full), 0);
        int nd = proto_encode_snapshot(buf, sizeof buf, &cur, &base);
        assert_cmp(nd, >, 0);
        assert_int_equal(proto_decode_snapshot(buf, (size_t)nd, &base, &delta), 0);
        assert_states_equal(&full.state, &delta.state);
        assert_states_equal(&full.state, &cur);
    }
}

/* Steps a real scenario with moving levers and checks that every quantised state survives
 * a full and a delta snapshot exactly, and that its view is within the stated bounds. */
static void run_real_world(const char *path, int steps, int *full_max, double *delta_mean)
{
    scenario *s = load_scenario(path);
    world *w = world_create(s);
    assert_non_null(w);
    world_inputs in;
    memset(&in, 0, sizeof in);
    proto_state prev, cur;
    proto_view v;
    msg_snapshot out;
    uint8_t buf[PROTO_MAX_SNAPSHOT];
    int have_prev = 0, n_delta = 0;
    long delta_sum = 0;
    double wp = 0, wa = 0, wq = 0;
    *full_max = 0;
    for (int i = 1; i <= steps; i++) {
        double t = i * s->dt;
        for (int c = 0; c < s->n_cranes; c++)
            for (int a = 0; a < s->cranes[c].n_axes; a++)
                in.crane[c].lever[a] = 0.8 * sin(0.7 * t + a + 2 * c);
        world_step(w, &in, s->dt);
        if (i % 2)
            continue;
        const world_state *ws = world_get_state(w);
        proto_state_from_world(&cur, s, ws, NULL);
        int nf = proto_encode_snapshot(buf, sizeof buf, &cur, NULL);
        assert_cmp(nf, >, 0);
        *full_max = nf > *full_max ? nf : *full_max;
        assert_int_equal(proto_decode_snapshot(buf, (size_t)nf, NULL, &out), 0);
        assert_states_equal(&out.state, &cur);
        if (have_prev) {
            int nd = proto_encode_snapshot(buf, sizeof buf, &cur, &prev);
            assert_between(nd, 1, nf);
            assert_int_equal(proto_decode_snapshot(buf, (size_t)nd, &prev, &out), 0);
            assert_states_equal(&out.state, &cur);
            delta_sum += nd;
            n_delta++;
        }
        proto_state_to_view(&out.state, s, &v);
        check_view(s, ws, &v, &wp, &wa, &wq);
        prev = cur;
        have_prev = 1;
    }
    *delta_mean = n_delta ? (double)delta_sum / n_delta : 0;
    printf("%s: %d cranes, %d bodies, %d ropes; full snapshot up to %d bytes, delta (60 Hz) "
           "mean %.1f bytes; worst error position %.3g m, angle %.3g rad, quaternion %.3g\n",
           path, s->n_cranes, s->n_bodies, s->n_ropes, *full_max, *delta_mean, wp, wa, wq);
    world_destroy(w);
    free(s);
}

static void test_states_of_real_worlds_encode_and_decode_exactly(void **state)
{
    (void)state;
    int fmax;
    double dmean;
    run_real_world("scenarios/s1-tandem-beam.json", 600, &fmax, &dmean);
    assert_cmp(fmax, <=, PROTO_MAX_SNAPSHOT);
    run_real_world("scenarios/s4-lr1600-capacity.json", 600, &fmax, &dmean);
    assert_cmp(fmax, <=, PROTO_MAX_SNAPSHOT);
}

static void test_the_largest_state_fits_in_1200_bytes(void **state)
{
    (void)state;
    uint64_t seed = 7;
    /* 1200 bytes of room plus a guard band that must stay untouched. */
    uint8_t buf[PROTO_MAX_SNAPSHOT + 256];
    proto_state a, b;
    msg_snapshot out;
    int worst_full = 0, worst_delta = 0;
    for (int trial = 0; trial < 300; trial++) {
        int ea = trial == 0 ? 1 : trial == 1 ? -1 : 0;
        max_state(&a, &seed, ea, 1000);
        memset(buf, 0xa5, sizeof buf);
        int n = proto_encode_snapshot(buf, sizeof buf, &a, NULL);
        assert_between(n, 1, PROTO_MAX_SNAPSHOT);
        for (size_t i = PROTO_MAX_SNAPSHOT; i < sizeof buf; i++)
            assert_int_equal(buf[i], 0xa5);
        assert_int_equal(proto_decode_snapshot(buf, (size_t)n, NULL, &out), 0);
        assert_states_equal(&out.state, &a);
        worst_full = n > worst_full ? n : worst_full;

        /* Adversarial delta: every value jumps from one extreme to the other (or random). */
        max_state(&b, &seed, trial == 0 ? -1 : trial == 1 ? 1 : 0, UINT32_MAX);
        b.paused = 0;
        memset(buf, 0xa5, sizeof buf);
        n = proto_encode_snapshot(buf, sizeof buf, &b, &a);
        if (n != PROTO_ENOSPACE)
            assert_between(n, 1, PROTO_MAX_SNAPSHOT);
        for (size_t i = PROTO_MAX_SNAPSHOT; i < sizeof buf; i++)
            assert_int_equal(buf[i], 0xa5);
        if (n > 0) {
            assert_int_equal(proto_decode_snapshot(buf, (size_t)n, &a, &out), 0);
            assert_states_equal(&out.state, &b);
            worst_delta = n > worst_delta ? n : worst_delta;
        }
    }
    printf("largest state (%d cranes x %d axes, %d bodies, %d ropes): full snapshot at most %d "
           "bytes, adversarial delta at most %d bytes (limit %d)\n",
           SIM_MAX_CRANES, SIM_MAX_AXES, SIM_MAX_BODIES, SIM_MAX_ROPES, worst_full, worst_delta,
           PROTO_MAX_SNAPSHOT);
    /* The analytic worst cases of docs/protocol.md 6.2 (reached exactly by
     * test_the_worst_case_snapshots_are_1067_bytes_full_and_1068_as_a_delta). */
    assert_cmp(worst_full, <=, 1067);
    assert_cmp(worst_delta, <=, 1068);

    /* A delta that does not fit a smaller buffer is refused, nothing written past it. */
    max_state(&a, &seed, 1, 1000);
    max_state(&b, &seed, -1, 2000);
    memset(buf, 0xa5, sizeof buf);
    assert_int_equal(proto_encode_snapshot(buf, 600, &b, &a), PROTO_ENOSPACE);
    for (size_t i = 600; i < sizeof buf; i++)
        assert_int_equal(buf[i], 0xa5);
}

static void test_typical_snapshot_sizes_are_small(void **state)
{
    (void)state;
    scenario *s = load_scenario("scenarios/s0-tower-lift.json");
    world *w = world_create(s);
    assert_non_null(w);
    world_inputs in;
    memset(&in, 0, sizeof in);
    uint8_t buf[PROTO_MAX_SNAPSHOT];
    proto_state ring[8], cur;
    int k = 0;
    /* Settle, then measure idle deltas. */
    for (int i = 0; i < 240; i++)
        world_step(w, &in, s->dt);
    proto_state_from_world(&ring[0], s, world_get_state(w), NULL);
    int full = proto_encode_snapshot(buf, sizeof buf, &ring[0], NULL);
    for (int i = 0; i < 2; i++)
        world_step(w, &in, s->dt);
    proto_state_from_world(&cur, s, world_get_state(w), NULL);
    int idle = proto_encode_snapshot(buf, sizeof buf, &cur, &ring[0]);

    /* Hoist the load off the truck while slewing and trolleying out, at 60 Hz (two steps a
     * tick) for 8 s: every body and rope moves. */
    long sum1 = 0, sum6 = 0;
    int n1 = 0, n6 = 0, max1 = 0, max6 = 0;
    const double lever[3] = {0.6, 0.5, -1.0}; /* slew, trolley, hoist up */
    for (int tick = 1; tick <= 480; tick++) {
        for (int a = 0; a < s->cranes[0].n_axes && a < 3; a++)
            in.crane[0].lever[a] = lever[a];
        for (int i = 0; i < 2; i++)
            world_step(w, &in, s->dt);
        proto_state_from_world(&cur, s, world_get_state(w), NULL);
        if (tick > 60) { /* after the ramps, at speed */
            int d1 = proto_encode_snapshot(buf, sizeof buf, &cur, &ring[(k + 7) % 8]);
            int d6 = proto_encode_snapshot(buf, sizeof buf, &cur, &ring[(k + 2) % 8]);
            assert_cmp(d1, >, 0);
            assert_cmp(d6, >, 0);
            sum1 += d1;
            sum6 += d6;
            n1++;
            n6++;
            max1 = d1 > max1 ? d1 : max1;
            max6 = d6 > max6 ? d6 : max6;
        }
        ring[k] = cur;
        k = (k + 1) % 8;
    }
    int moving_full = proto_encode_snapshot(buf, sizeof buf, &cur, NULL);
    printf("s0 sizes: full snapshot %d bytes at rest, %d moving; idle delta %d bytes; moving "
           "delta against the previous tick mean %.1f (max %d) bytes, against a 6-tick-old "
           "baseline mean %.1f (max %d) bytes\n",
           full, moving_full, idle, (double)sum1 / n1, max1, (double)sum6 / n6, max6);
    assert_between(idle, 1, 12);
    assert_cmp((double)sum1 / n1, <=, 90.0);
    world_destroy(w);
    free(s);
}

/* ------------------------------------------------------------------------------------------
 * Names
 */
/* The cookie handshake's datagrams against their golden bytes in docs/protocol.md §2.1, and
 * the cookie read from the golden ENet CONNECT there (data 0x89ABCDEF, connect id
 * 0x01234567, 2 channels). */
static void test_cookie_datagrams_match_the_goldens(void **state)
{
    (void)state;
    static const uint8_t req[] = {0xff, 0xff, 0x43, 0x4b, 0x01, 0x01, 0x00, 0x00,
                                  0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00};
    static const uint8_t rep[] = {0xff, 0xff, 0x43, 0x4b, 0x02, 0x01,
                                  0x00, 0x00, 0xef, 0xcd, 0xab, 0x89};
    static const uint8_t connect[] = {
        0x8f, 0xff, 0x04, 0xd2, 0x82, 0xff, 0x00, 0x01, 0x00, 0x00, 0xff, 0xff, 0x00,
        0x00, 0x05, 0x70, 0x00, 0x00, 0x80, 0x00, 0x00, 0x00, 0x00, 0x02, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x13, 0x88, 0x00, 0x00, 0x00,
        0x02, 0x00, 0x00, 0x00, 0x02, 0x01, 0x23, 0x45, 0x67, 0x89, 0xab, 0xcd, 0xef};
    uint8_t out[64];
    assert_int_equal(proto_encode_cookie_request(out, sizeof out), sizeof req);
    assert_memory_equal(out, req, sizeof req);
    assert_int_equal(proto_decode_cookie_request(req, sizeof req), 0);
    assert_int_equal(proto_encode_cookie_reply(out, sizeof out, 0x89abcdefu), sizeof rep);
    assert_memory_equal(out, rep, sizeof rep);
    uint32_t cookie = 0;
    assert_int_equal(proto_decode_cookie_reply(rep, sizeof rep, &cookie), 0);
    assert_int_equal(cookie, 0x89abcdefu);
    assert_cmp(sizeof rep, <=, sizeof req); /* the reply never outgrows the request */
    assert_int_equal(proto_is_cookie_datagram(req, sizeof req), 1);
    assert_int_equal(proto_is_cookie_datagram(connect, sizeof connect), 0);

    /* Wrong sizes, kinds, versions and padding are refused. */
    uint8_t bad[sizeof req];
    assert_int_equal(proto_decode_cookie_request(req, sizeof req - 1), PROTO_ETRUNC);
    memcpy(bad, req, sizeof req);
    bad[15] = 1;
    assert_int_equal(proto_decode_cookie_request(bad, sizeof bad), PROTO_ERANGE);
    memcpy(bad, req, sizeof req);
    bad[5] = 2;
    assert_int_equal(proto_decode_cookie_request(bad, sizeof bad), PROTO_ETYPE);
    assert_int_equal(proto_decode_cookie_request(rep, sizeof rep), PROTO_ETRUNC);
    assert_int_equal(proto_decode_cookie_reply(req, sizeof req, &cookie), PROTO_ETRAILING);

    proto_enet_connect_info c;
    assert_int_equal(proto_enet_connect(connect, sizeof connect, &c), 1);
    assert_int_equal(c.data, 0x89abcdefu);
    assert_int_equal(c.connect_id, 0x01234567u);
    assert_int_equal(c.channels, 2);
    /* Without the sent time (header 2 bytes) it is the same connect. */
    uint8_t short_head[sizeof connect - 2];
    memcpy(short_head, connect + 2, sizeof short_head);
    short_head[0] = 0x0f;
    short_head[1] = 0xff;
    memcpy(short_head + 2, connect + 4, sizeof connect - 4);
    assert_int_equal(proto_enet_connect(short_head, sizeof short_head, &c), 1);
    assert_int_equal(c.data, 0x89abcdefu);
    /* To a peer (id 5): not the connect path. */
    uint8_t to_peer[sizeof connect];
    memcpy(to_peer, connect, sizeof connect);
    to_peer[0] = 0x80;
    to_peer[1] = 0x05;
    assert_int_equal(proto_enet_connect(to_peer, sizeof to_peer, &c), 0);
    /* To no peer but not a lone CONNECT: compressed, truncated, longer, another command. */
    memcpy(to_peer, connect, sizeof connect);
    to_peer[0] = 0xcf;
    assert_int_equal(proto_enet_connect(to_peer, sizeof to_peer, &c), PROTO_ERANGE);
    assert_int_equal(proto_enet_connect(connect, sizeof connect - 1, &c), PROTO_ETRUNC);
    uint8_t longer[sizeof connect + 1] = {0};
    memcpy(longer, connect, sizeof connect);
    assert_int_equal(proto_enet_connect(longer, sizeof longer, &c), PROTO_ETRAILING);
    memcpy(to_peer, connect, sizeof connect);
    to_peer[4] = 0x85; /* PING */
    assert_int_equal(proto_enet_connect(to_peer, sizeof to_peer, &c), PROTO_ETYPE);
}

/* Issue 17 item 13 (docs/protocol.md 6.1): when a body turns past the point where another
 * quaternion component is the largest, a delta carries the new q_big and the three values
 * as differences against the baseline's q3 at the same index (which then named other
 * components). A body upright (q_big w, q3 0) turned 120 degrees about x is (0.5, 0.866, 0,
 * 0): q_big x, q3 = (w, y, z) = (round(0.5 * 32767 * sqrt2) = 23170, 0, 0). */
static void test_an_orientation_delta_across_a_change_of_the_largest_component(void **state)
{
    (void)state;
    static proto_state base, cur;
    memset(&base, 0, sizeof base);
    base.tick = 100;
    base.step_hz = 120;
    base.n_bodies = 1;
    base.body[0].x[2] = 5000;
    cur = base;
    cur.tick = 106;
    cur.body[0].q_big = 1;
    cur.body[0].q3[0] = 23170;
    uint8_t buf[PROTO_MAX_SNAPSHOT];
    int n = proto_encode_snapshot(buf, sizeof buf, &cur, &base);
    if (n <= 0)
        fail_msg("encode: %s", proto_strerror(n));
    msg_snapshot *out = malloc(sizeof *out);
    assert_non_null(out);
    assert_int_equal(proto_decode_snapshot(buf, (size_t)n, &base, out), 0);
    assert_int_equal(out->baseline_tick, 100);
    assert_int_equal(out->state.body[0].q_big, 1);
    assert_int_equal(out->state.body[0].q3[0], 23170);
    assert_int_equal(out->state.body[0].q3[1], 0);
    assert_int_equal(out->state.body[0].q3[2], 0);
    /* And back (q_big x -> w) against the turned one, with a baseline q3 of 23170 at index
     * 0 that the new w-largest q3[0] (the x component, 0 again) differs from. */
    static proto_state back;
    back = base;
    back.tick = 112;
    n = proto_encode_snapshot(buf, sizeof buf, &back, &cur);
    assert_cmp(n, >, 0);
    assert_int_equal(proto_decode_snapshot(buf, (size_t)n, &cur, out), 0);
    assert_int_equal(out->state.body[0].q_big, 0);
    assert_int_equal(out->state.body[0].q3[0], 0);
    free(out);
}

/* A load that turns past 90 degrees on its hook, from a real orientation to the bytes of
 * docs/protocol.md 6.1 ("Example, orientation across a change of the largest component"):
 * yawed 80 degrees about z (tilted 12 degrees about x) w is its largest component; yawed 105
 * degrees z is. The quaternion yaw(a) * tilt(b) = (cos a/2 cos b/2, cos a/2 sin b/2,
 * sin a/2 sin b/2, sin a/2 cos b/2) and its smallest three, round(c * 32767 * sqrt 2) per
 * section 5, are computed here; the bytes were worked out from the document's bit layout
 * by a reference written from the document alone, not by this encoder. The delta must
 * decode to exactly the orientation the turned load's full snapshot carries. */
static void yawed_tilted(double yaw_deg, double tilt_deg, double c[4])
{
    double a = yaw_deg * M_PI / 360.0, b = tilt_deg * M_PI / 360.0;
    c[0] = cos(a) * cos(b);
    c[1] = cos(a) * sin(b);
    c[2] = sin(a) * sin(b);
    c[3] = sin(a) * cos(b);
}

/* The load of ws at `tick`, yawed yaw_deg and tilted 12 degrees (its quaternion in c),
 * quantised into out. */
static void turned_load(const scenario *sc, world_state *ws, uint32_t tick, double yaw_deg,
                        double c[4], proto_state *out)
{
    yawed_tilted(yaw_deg, 12, c);
    ws->tick = tick;
    ws->body[0].q = (quat){c[0], c[1], c[2], c[3]};
    proto_state_from_world(out, sc, ws, NULL);
}

/* The body's q_big is `big` and its q3 the other components of c in (w, x, y, z) order,
 * each round(c * 32767 * sqrt 2) (docs/protocol.md 5). */
static void expect_smallest_three(const proto_body *b, const double c[4], int big)
{
    assert_int_equal(b->q_big, big);
    for (int i = 0, k = 0; i < 4; i++)
        if (i != big)
            assert_int_equal(b->q3[k++], lround(c[i] * 32767 * sqrt(2.0)));
}

static void test_a_load_turned_past_90_degrees_decodes_from_a_delta_as_from_a_full_snapshot(
    void **state)
{
    (void)state;
    static scenario sc;
    static world_state ws;
    static proto_state base, cur;
    memset(&sc, 0, sizeof sc);
    memset(&ws, 0, sizeof ws);
    sc.dt = 1.0 / 120.0;
    sc.n_bodies = 1;
    ws.body[0].x = v3(0, 0, 5.0);
    ws.body[0].w = v3(0, 0, 0.374); /* 25 degrees in the 140 ticks (1.17 s) between */

    double c[4];
    turned_load(&sc, &ws, 100, 80, c, &base);
    expect_smallest_three(&base.body[0], c, 0); /* w largest: x, y, z are sent */
    turned_load(&sc, &ws, 240, 105, c, &cur);
    expect_smallest_three(&cur.body[0], c, 3); /* z largest: w, x, y are sent */

    /* docs/protocol.md 6.1: the baseline's full snapshot (seq 0) and the delta (seq 1). */
    static const uint8_t full[] = {0x43, 0x06, 0x00, 0x64, 0x00, 0x78, 0x08, 0x60, 0x42, 0x3a, 0x49,
                                   0xff, 0x9c, 0xd4, 0x30, 0xdd, 0x9d, 0x07, 0x92, 0xbd, 0x00};
    static const uint8_t delta[] = {0x43, 0x06, 0x01, 0xf0, 0x01, 0x8c, 0x01, 0x08, 0x20,
                                    0x0f, 0xcb, 0x2f, 0x30, 0x59, 0xe0, 0xb9, 0xe4, 0x00};
    uint8_t buf[PROTO_MAX_SNAPSHOT];
    int n = proto_encode_snapshot(buf, sizeof buf, &base, NULL);
    if (n > 0)
        proto_snapshot_stamp(buf, (size_t)n, 0);
    assert_bytes("SNAPSHOT (full, yawed 80 degrees)", buf, n, full, sizeof full);
    n = proto_encode_snapshot(buf, sizeof buf, &cur, &base);
    if (n > 0)
        proto_snapshot_stamp(buf, (size_t)n, 1);
    assert_bytes("SNAPSHOT (delta, yawed 105 degrees)", buf, n, delta, sizeof delta);

    /* A client's view: the documented bytes decoded in turn. */
    msg_snapshot *got_base = malloc(sizeof *got_base), *got = malloc(sizeof *got),
                 *got_full = malloc(sizeof *got_full);
    assert_non_null(got_base);
    assert_non_null(got);
    assert_non_null(got_full);
    assert_int_equal(proto_decode_snapshot(full, sizeof full, NULL, got_base), 0);
    assert_int_equal(proto_decode_snapshot(delta, sizeof delta, &got_base->state, got), 0);
    assert_int_equal(got->baseline_tick, 100);
    n = proto_encode_snapshot(buf, sizeof buf, &cur, NULL);
    assert_cmp(n, >, 0);
    assert_int_equal(proto_decode_snapshot(buf, (size_t)n, NULL, got_full), 0);
    const proto_body *d = &got->state.body[0], *f = &got_full->state.body[0];
    assert_int_equal(d->q_big, f->q_big);
    assert_int_equal(d->q_big, 3);
    for (int k = 0; k < 3; k++) {
        assert_int_equal(d->q3[k], f->q3[k]);
        assert_int_equal(d->q3[k], cur.body[0].q3[k]);
    }
    assert_int_equal(d->w[2], 374);
    assert_int_equal(d->x[2], 5000);
    /* And the rebuilt rotation is the load's, within section 5's 1e-4 per component. */
    proto_view *v = malloc(sizeof *v);
    assert_non_null(v);
    proto_state_to_view(&got->state, &sc, v);
    assert_near(v->q_body[0].w, c[0], 1e-4);
    assert_near(v->q_body[0].x, c[1], 1e-4);
    assert_near(v->q_body[0].y, c[2], 1e-4);
    assert_near(v->q_body[0].z, c[3], 1e-4);
    free(v);
    free(got_base);
    free(got);
    free(got_full);
}

static void test_names_of_errors_roles_and_events(void **state)
{
    (void)state;
    assert_string_equal(proto_strerror(PROTO_ETRAILING), "trailing bytes after message");
    assert_string_equal(proto_strerror(-99), "unknown error");
    assert_string_equal(proto_role_name(ROLE_OPERATOR), "operator");
    assert_string_equal(proto_role_name(ROLE_SIGNAL), "signal");
    assert_string_equal(proto_role_name(ROLE_INSTRUCTOR), "instructor");
    assert_string_equal(proto_role_name(ROLE_OBSERVER), "observer");
    assert_string_equal(proto_role_name(ROLE_NONE), "none");
    assert_string_equal(proto_event_name(EV_COLLISION), "collision");
    assert_string_equal(proto_event_name(EV_OVERLOAD_CUTOUT), "overload_cutout");
    const char *names[] = {"signal",          "role_joined",   "role_left", "operator_lost",
                           "paused",          "resumed",       "reset",     "wind_set",
                           "fault",           "session_ended", "deadman",   "recording_stopped",
                           "replay_diverged", "branch_opened", "replay_end", "switched",
                           "session_opened",  "gust"};
    for (int i = 0; i <= PEV_GUST - PEV_SIGNAL; i++)
        assert_string_equal(proto_event_name(PEV_SIGNAL + i), names[i]);
    assert_string_equal(proto_event_name(EV__COUNT), "unknown");
    assert_string_equal(proto_event_name(PEV_GUST + 1), "unknown");
    assert_string_equal(proto_event_name(PEV_RECORDING_STOPPED), "recording_stopped");
    assert_string_equal(proto_event_name(PEV_REPLAY_END), "replay_end");
    assert_string_equal(proto_event_name(-1), "unknown");
    /* the examiner's (docs/debrief.md); 54 is kept spare */
    assert_string_equal(proto_event_name(PEV_DEDUCTION), "deduction");
    assert_string_equal(proto_event_name(PEV_SCORE), "score");
    assert_string_equal(proto_event_name(54), "unknown");
    assert_string_equal(proto_event_name(PEV_HORN), "horn");
    assert_int_equal(PEV_HORN, 56);
    assert_string_equal(proto_event_name(57), "unknown");
    const uint8_t one[] = {PROTO_MAGIC};
    assert_int_equal(proto_peek_type(one, 1), PROTO_ETRUNC);
    assert_int_equal(proto_peek_type(NULL, 0), PROTO_ETRUNC);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bits_fill_each_byte_from_its_least_significant_bit),
        cmocka_unit_test(test_cookie_datagrams_match_the_goldens),
        cmocka_unit_test(test_replay_deductions_match_the_documented_bytes),
        cmocka_unit_test(
            test_a_load_turned_past_90_degrees_decodes_from_a_delta_as_from_a_full_snapshot),
        cmocka_unit_test(test_an_orientation_delta_across_a_change_of_the_largest_component),
        cmocka_unit_test(test_deduction_and_score_events_round_trip),
        cmocka_unit_test(test_varints_match_the_worked_example_in_the_docs),
        cmocka_unit_test(test_a_varint_longer_than_ten_bytes_is_out_of_range),
        cmocka_unit_test(test_the_sticky_error_stops_every_later_read_and_write),
        cmocka_unit_test(test_strings_are_length_limited_and_never_overrun_the_output),
        cmocka_unit_test(test_hello_welcome_and_reject_round_trip),
        cmocka_unit_test(test_input_and_ack_round_trip),
        cmocka_unit_test(test_events_signals_and_instructor_commands_round_trip),
        cmocka_unit_test(test_session_list_and_roster_round_trip),
        cmocka_unit_test(test_replay_messages_match_the_documented_bytes_and_round_trip),
        cmocka_unit_test(test_handshake_messages_match_the_documented_bytes),
        cmocka_unit_test(test_input_and_ack_match_the_documented_bytes),
        cmocka_unit_test(test_events_signals_and_instructor_commands_match_the_documented_bytes),
        cmocka_unit_test(test_the_lists_match_the_documented_bytes),
        cmocka_unit_test(test_snapshots_match_the_documented_bytes),
        cmocka_unit_test(test_a_snapshot_carries_the_sequence_byte_the_server_stamps),
        cmocka_unit_test(test_snapshots_round_trip_full_and_delta),
        cmocka_unit_test(test_positions_are_sent_against_their_prediction_from_the_rates),
        cmocka_unit_test(test_every_decoder_refuses_every_truncation),
        cmocka_unit_test(test_every_decoder_refuses_a_wrong_magic_a_wrong_type_and_trailing_bytes),
        cmocka_unit_test(test_out_of_range_counts_and_fields_are_refused),
        cmocka_unit_test(test_encoders_report_a_buffer_too_small_and_write_nothing_past_it),
        cmocka_unit_test(test_quantisation_stays_within_its_stated_bounds),
        cmocka_unit_test(test_huge_and_non_finite_values_saturate),
        cmocka_unit_test(test_a_delta_decodes_to_the_same_state_as_a_full_snapshot),
        cmocka_unit_test(test_states_of_real_worlds_encode_and_decode_exactly),
        cmocka_unit_test(test_the_largest_state_fits_in_1200_bytes),
        cmocka_unit_test(test_the_worst_case_snapshots_are_1067_bytes_full_and_1068_as_a_delta),
        cmocka_unit_test(test_typical_snapshot_sizes_are_small),
        cmocka_unit_test(test_names_of_errors_roles_and_events),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
