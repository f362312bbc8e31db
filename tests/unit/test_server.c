/*
 * test_server.c: the server's logic without sockets. The server runs on a fake transport
 * that records what it would send, with times passed in, so handshakes, authority,
 * deadmen, snapshots and events are checked message by message. The pieces below the
 * server (join-code specs, the flood filter's buckets, input staleness) are tested on
 * their own first.
 */
#define _GNU_SOURCE /* mkdtemp, readlink, dup2 */
#include "server_local.h"

#include <dirent.h>
#include <math.h>
#include <fcntl.h>
#include <unistd.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include <cjson/cJSON.h>

#include "../support/asserts.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define SCENARIO CRANE_SOURCE_DIR "/scenarios/s0-tower-lift.json"
#define TANDEM CRANE_SOURCE_DIR "/scenarios/s1-tandem-beam.json"
#define CODES "operator:TC1=1111,signal=2222,instructor=3333,observer=4444"

/* ------------------------------------------------------------------------------------------
 * Fake transport: every message sent, per slot, in order.
 */
#define FAKE_SLOTS 16
#define FAKE_MSGS 4096

typedef struct {
    int slot, channel;
    size_t len;
    uint8_t *data;
} fake_msg;

typedef struct {
    int n;
    fake_msg m[FAKE_MSGS];
    int disconnected[FAKE_SLOTS];
} fake_net;

static int fake_send(void *ctx, int slot, int channel, const uint8_t *buf, size_t len)
{
    fake_net *f = ctx;
    if (f->n >= FAKE_MSGS)
        return -1;
    fake_msg *m = &f->m[f->n++];
    m->slot = slot;
    m->channel = channel;
    m->len = len;
    m->data = malloc(len);
    memcpy(m->data, buf, len);
    return 0;
}

static void fake_disconnect(void *ctx, int slot)
{
    fake_net *f = ctx;
    f->disconnected[slot]++;
}

static uint32_t fake_rtt(void *ctx, int slot)
{
    (void)ctx;
    (void)slot;
    return 1;
}

static void fake_clear(fake_net *f)
{
    for (int i = 0; i < f->n; i++)
        free(f->m[i].data);
    f->n = 0;
}

typedef struct {
    fake_net net;
    sv_server *srv;
    uint64_t now;
} fixture;

/* A server on the fake transport with the scenarios (NULL-terminated) and codes. data_dir
 * NULL: nothing is recorded (unit tests leave no files behind). */
static fixture *make_server_fixture(const char *const *scenarios, const char *codes,
                                    const char *data_dir)
{
    fixture *fx = calloc(1, sizeof *fx);
    assert_non_null(fx);
    sv_config cfg;
    sv_config_defaults(&cfg);
    cfg.record = data_dir != NULL;
    if (data_dir)
        cfg.data_dir = data_dir;
    for (; *scenarios; scenarios++)
        cfg.scenarios[cfg.n_scenarios++] = *scenarios;
    cfg.codes = codes;
    cfg.max_clients = FAKE_SLOTS;
    sv_transport tr = {
        .ctx = &fx->net, .send = fake_send, .disconnect = fake_disconnect, .rtt_ms = fake_rtt};
    char err[512];
    int ec;
    fx->srv = sv_server_create(&cfg, &tr, err, sizeof err, &ec);
    if (!fx->srv)
        fail_msg("sv_server_create: %s", err);
    fx->now = 1000;
    return fx;
}

static fixture *make_fixture(const char *scenario_path, const char *codes)
{
    return make_server_fixture((const char *[]){scenario_path, NULL}, codes, NULL);
}

static int setup(void **state)
{
    *state = make_fixture(SCENARIO, CODES);
    return 0;
}

static int teardown(void **state)
{
    fixture *fx = *state;
    fake_clear(&fx->net);
    sv_server_destroy(fx->srv);
    free(fx);
    return 0;
}

static void send_hello(fixture *fx, int slot, uint16_t version, const char *code, const char *name)
{
    msg_hello h = {.version = version};
    snprintf(h.code, sizeof h.code, "%s", code);
    snprintf(h.name, sizeof h.name, "%s", name);
    uint8_t buf[128];
    int n = proto_encode_hello(buf, sizeof buf, &h);
    assert_int_gt(n, 0);
    sv_server_on_receive(fx->srv, slot, PROTO_CH_CONTROL, buf, (size_t)n, fx->now);
}

static void join(fixture *fx, int slot, const char *code, const char *name)
{
    char addr[32];
    snprintf(addr, sizeof addr, "127.0.0.1:%d", 40000 + slot);
    sv_server_on_connect(fx->srv, slot, addr, fx->now);
    send_hello(fx, slot, PROTO_VERSION, code, name);
}

/* Whether message i is of `type` and went to slot (any slot when slot < 0). */
static int msg_is(const fixture *fx, int i, int slot, int type)
{
    const fake_msg *m = &fx->net.m[i];
    return (slot < 0 || m->slot == slot) && proto_peek_type(m->data, m->len) == type;
}

/* Index of the first message of `type` to `slot` (any slot when slot < 0) from message
 * `from` on, or -1. */
static int find_msg(const fixture *fx, int slot, int type, int from)
{
    for (int i = from; i < fx->net.n; i++)
        if (msg_is(fx, i, slot, type))
            return i;
    return -1;
}

/* Index of the newest message of `type` to `slot`, or -1. */
static int last_msg(const fixture *fx, int slot, int type)
{
    for (int i = fx->net.n - 1; i >= 0; i--)
        if (msg_is(fx, i, slot, type))
            return i;
    return -1;
}

/* Moves *i on to the next message of `type` to `slot` (any slot when slot < 0); 0 when
 * there is none. Walks them all, oldest first, as for (int i = -1; next_msg(..., &i);). */
static int next_msg(const fixture *fx, int slot, int type, int *i)
{
    *i = find_msg(fx, slot, type, *i + 1);
    return *i >= 0;
}

static int count_msgs(const fixture *fx, int slot, int type)
{
    int n = 0;
    for (int i = -1; next_msg(fx, slot, type, &i);)
        n++;
    return n;
}

/* Message i, an event, decoded (fails the test when it does not decode). */
static msg_event event_at(const fixture *fx, int i)
{
    msg_event ev;
    assert_int_equal(proto_decode_event(fx->net.m[i].data, fx->net.m[i].len, &ev), 0);
    return ev;
}

static msg_reject last_reject(const fixture *fx, int slot)
{
    msg_reject r;
    memset(&r, 0, sizeof r);
    int i = last_msg(fx, slot, MSG_REJECT);
    if (i < 0)
        fail_msg("no reject sent to slot %d", slot);
    assert_int_equal(proto_decode_reject(fx->net.m[i].data, fx->net.m[i].len, &r), 0);
    return r;
}

/* The first welcome sent to slot, decoded (fails the test when there is none). */
static msg_welcome first_welcome(const fixture *fx, int slot)
{
    msg_welcome w;
    memset(&w, 0, sizeof w);
    int i = find_msg(fx, slot, MSG_WELCOME, 0);
    if (i < 0)
        fail_msg("no welcome sent to slot %d", slot);
    assert_int_equal(proto_decode_welcome(fx->net.m[i].data, fx->net.m[i].len, &w), 0);
    return w;
}

/* Number of events of `type` sent to slot (and the last one in *out). */
static int count_events(const fixture *fx, int slot, int type, msg_event *out)
{
    int n = 0;
    for (int i = -1; next_msg(fx, slot, MSG_EVENT, &i);) {
        msg_event ev = event_at(fx, i);
        if (ev.type == type) {
            n++;
            if (out)
                *out = ev;
        }
    }
    return n;
}

static void tick(fixture *fx, int n)
{
    for (int i = 0; i < n; i++) {
        fx->now += 16;
        sv_server_tick(fx->srv, fx->now);
    }
}

static void send_input(fixture *fx, int slot, uint32_t seq, double hoist, uint32_t ack)
{
    msg_input m;
    memset(&m, 0, sizeof m);
    m.ack_tick = ack;
    m.n_axes = (uint8_t)fx->srv->sessions[0]->sc->cranes[0].n_axes;
    m.n_frames = 1;
    m.frames[0].seq = seq;
    int h = fx->srv->sessions[0]->crane[0].hoist_axis;
    m.frames[0].lever[h] = (int16_t)(hoist * 32767);
    uint8_t buf[PROTO_MAX_CLIENT_MSG];
    int n = proto_encode_input(buf, sizeof buf, &m);
    assert_int_gt(n, 0);
    sv_server_on_receive(fx->srv, slot, PROTO_CH_STATE, buf, (size_t)n, fx->now);
}

/* ------------------------------------------------------------------------------------------
 * Join codes
 */
static void codes_spec_with_every_role_parses(void **state)
{
    (void)state;
    sv_code_spec cs[8];
    int n;
    char err[256];
    assert_int_equal(sv_codes_parse(CODES, cs, 8, &n, err, sizeof err), 0);
    assert_int_equal(n, 4);
    assert_int_equal(cs[0].role, ROLE_OPERATOR);
    assert_string_equal(cs[0].crane, "TC1");
    assert_string_equal(cs[0].code, "1111");
    assert_int_equal(cs[3].role, ROLE_OBSERVER);
    assert_string_equal(cs[3].code, "4444");
}

static void codes_spec_errors_name_the_item(void **state)
{
    (void)state;
    sv_code_spec cs[8];
    int n;
    char err[256];
    assert_int_equal(sv_codes_parse("pilot=1234", cs, 8, &n, err, sizeof err), SV_ECODES);
    assert_contains(err, "unknown role 'pilot'");
    assert_int_equal(sv_codes_parse("signal=1234,observer=1234", cs, 8, &n, err, sizeof err),
                     SV_ECODES);
    assert_contains(err, "given twice");
    assert_int_equal(sv_codes_parse("signal=1234,signal=5678", cs, 8, &n, err, sizeof err),
                     SV_ECODES);
    assert_int_equal(sv_codes_parse("signal=12 4", cs, 8, &n, err, sizeof err), SV_ECODES);
    assert_int_equal(sv_codes_parse("signal=12", cs, 8, &n, err, sizeof err), SV_ECODES);
    assert_int_equal(sv_codes_parse("signal:TC1=1234", cs, 8, &n, err, sizeof err), SV_ECODES);
    assert_int_equal(sv_codes_parse("operator", cs, 8, &n, err, sizeof err), SV_ECODES);
    assert_int_equal(sv_codes_parse("", cs, 8, &n, err, sizeof err), SV_ECODES);
}

/* Random codes are "XXXX-XXXX" from the 32 letters and digits without 0, O, 1 and I, and
 * every letter is as likely as any other: 2,000 codes give 16,000 letters, 500 of each
 * expected (binomial sd 22; the range is 4.5 sd). A code without the dash, in lower case
 * or with spaces is the same code. */
static void random_codes_are_eight_letters_without_look_alikes(void **state)
{
    (void)state;
    const char *alphabet = "23456789ABCDEFGHJKLMNPQRSTUVWXYZ";
    assert_int_equal(strlen(alphabet), SV_CODE_ALPHABET);
    int count[SV_CODE_ALPHABET] = {0};
    for (int i = 0; i < 2000; i++) {
        char c[PROTO_CODE_LEN + 1];
        assert_int_equal(sv_codes_random(c), 0);
        assert_int_equal(strlen(c), 9);
        assert_int_equal(c[4], '-');
        if (!sv_codes_valid(c))
            fail_msg("sv_codes_random made '%s', which sv_codes_valid refuses", c);
        for (int k = 0; k < 9; k++) {
            if (k == 4)
                continue;
            const char *at = strchr(alphabet, c[k]);
            if (!at || !c[k])
                fail_msg("code '%s': letter %d '%c' is not in %s", c, k, c[k], alphabet);
            count[at - alphabet]++;
        }
    }
    for (int k = 0; k < SV_CODE_ALPHABET; k++)
        assert_in_range(count[k], 400, 600);
    assert_true(sv_codes_equal("K7Q2-M9XA", "k7q2m9xa"));
    assert_true(sv_codes_equal("K7Q2-M9XA", "k7q2 m9xa"));
    assert_false(sv_codes_equal("K7Q2-M9XA", "K7Q2-M9XB"));
    assert_false(sv_codes_equal("-", ""));
}

/* The failed-join limiter against its schedule written out here: three wrong codes free,
 * then waits of 1, 2, 4, 8 and 16 s, the 9th wrong code bans for 15 min; the whole server
 * takes 30 wrong codes at once and then 1 a second, while an address without a wrong code
 * is still heard; an address is forgotten an hour after its last wrong code. */
static void wrong_codes_back_off_then_ban(void **state)
{
    (void)state;
    static sv_join_limiter l;
    sv_limiter_join_init(&l);
    uint64_t t = 1000, wait = 0;
    const uint32_t a = 0x0100000a, b = 0x0200000a;
    const uint64_t schedule[] = {0, 0, 0, 1000, 2000, 4000, 8000, 16000, 900000, 900000};
    for (int i = 0; i < 10; i++) {
        assert_int_equal(sv_limiter_join_check(&l, a, t, &wait), SV_JOIN_OK);
        uint64_t w = sv_limiter_join_wrong(&l, a, t);
        assert_int_equal(w, schedule[i]);
        if (w) {
            assert_int_equal(sv_limiter_join_check(&l, a, t + w - 1, &wait),
                             i >= 8 ? SV_JOIN_BANNED : SV_JOIN_BACKOFF);
            assert_int_equal(wait, 1);
            assert_int_equal(sv_limiter_join_check(&l, b, t + w - 1, &wait), SV_JOIN_OK);
        }
        t += w;
    }
    assert_int_equal(l.wrong, 10);
    assert_int_equal(l.bans, 1);
    /* An hour after the last wrong code (and past the ban) the address starts clean. */
    t += SV_JOIN_FORGET_MS;
    assert_int_equal(sv_limiter_join_check(&l, a, t, &wait), SV_JOIN_OK);
    assert_int_equal(sv_limiter_join_wrong(&l, a, t), 0);
}

static void the_server_budget_of_wrong_codes_spares_clean_addresses(void **state)
{
    (void)state;
    static sv_join_limiter l;
    sv_limiter_join_init(&l);
    uint64_t t = 5000, wait = 0;
    /* 30 addresses with one wrong code each, all at once: the burst. */
    for (uint32_t ip = 1; ip <= 30; ip++) {
        assert_int_equal(sv_limiter_join_check(&l, ip, t, &wait), SV_JOIN_OK);
        sv_limiter_join_wrong(&l, ip, t);
    }
    /* Spent: an address on record waits about a second for the next token ... */
    assert_int_equal(sv_limiter_join_check(&l, 7, t, &wait), SV_JOIN_SERVER_BUSY);
    assert_in_range(wait, 1000, 1001);
    /* ... a clean one is heard. */
    assert_int_equal(sv_limiter_join_check(&l, 1000, t, &wait), SV_JOIN_OK);
    /* One token a second. */
    assert_int_equal(sv_limiter_join_check(&l, 7, t + 999, &wait), SV_JOIN_SERVER_BUSY);
    assert_int_equal(sv_limiter_join_check(&l, 7, t + 1000, &wait), SV_JOIN_OK);
    sv_limiter_join_wrong(&l, 7, t + 1000);
    assert_int_equal(sv_limiter_join_check(&l, 8, t + 1000, &wait), SV_JOIN_SERVER_BUSY);
    /* One log line for all of it, none again within the period. */
    FILE *log = tmpfile();
    assert_non_null(log);
    sv_limiter_join_report(&l, t + 1000, log);
    sv_limiter_join_report(&l, t + 2000, log);
    long size = ftell(log);
    rewind(log);
    char line[256] = "";
    assert_non_null(fgets(line, sizeof line, log));
    assert_int_equal((long)strlen(line), size);
    assert_contains(line, "join limiter: 31 wrong codes, 3 joins refused");
    fclose(log);
}

/* A cookie verifies in the window it was made in and the next one (10 to 20 s), not after;
 * it is bound to the address, the port and the key. */
static void cookies_are_bound_to_address_port_key_and_time(void **state)
{
    (void)state;
    sv_cookie_key k, k2;
    assert_int_equal(sv_cookie_init(&k), 0);
    assert_int_equal(sv_cookie_init(&k2), 0);
    const uint32_t ip = 0x0100007f;
    const uint16_t port = 40000;
    const uint64_t t = 123 * (uint64_t)SV_COOKIE_WINDOW_MS + 9999; /* the end of a window */
    uint32_t c = sv_cookie_make(&k, ip, port, t);
    assert_int_equal(sv_cookie_check(&k, ip, port, c, t), 1);
    assert_int_equal(sv_cookie_check(&k, ip, port, c, t + SV_COOKIE_WINDOW_MS), 1);
    assert_int_equal(sv_cookie_check(&k, ip, port, c, t + SV_COOKIE_WINDOW_MS + 1), 0);
    assert_int_equal(sv_cookie_check(&k, ip, port, c, t - SV_COOKIE_WINDOW_MS), 0);
    assert_int_equal(sv_cookie_check(&k, ip, (uint16_t)(port + 1), c, t), 0);
    assert_int_equal(sv_cookie_check(&k, ip + 1, port, c, t), 0);
    assert_int_equal(sv_cookie_check(&k2, ip, port, c, t), 0);
    /* Neighbouring ports get unrelated cookies: of 1,000, none repeats. */
    uint32_t seen[1000];
    for (int i = 0; i < 1000; i++) {
        seen[i] = sv_cookie_make(&k, ip, (uint16_t)(port + i), t);
        for (int j = 0; j < i; j++)
            assert_int_not_equal(seen[i], seen[j]);
    }
}

static void every_seat_gets_a_unique_code(void **state)
{
    fixture *fx = make_fixture(TANDEM, "operator:A=1111");
    const sv_session *s = fx->srv->sessions[0];
    assert_int_equal(s->n_seats, 5); /* two operators, signal, instructor, observer */
    assert_string_equal(s->seats[0].code, "1111");
    for (int i = 0; i < s->n_seats; i++)
        for (int k = i + 1; k < s->n_seats; k++)
            assert_string_not_equal(s->seats[i].code, s->seats[k].code);
    *state = fx;
    teardown(state);
}

static void operator_code_without_crane_is_refused_for_two_cranes(void **state)
{
    (void)state;
    sv_config cfg;
    sv_config_defaults(&cfg);
    cfg.record = 0; /* unit tests leave no files behind */
    cfg.scenarios[cfg.n_scenarios++] = TANDEM;
    cfg.codes = "operator=1111";
    char err[512];
    int ec;
    assert_null(sv_server_create(&cfg, NULL, err, sizeof err, &ec));
    assert_int_equal(ec, SV_EXIT_USAGE);
    assert_contains(err, "name the crane");
    cfg.codes = "operator:Z=1111";
    assert_null(sv_server_create(&cfg, NULL, err, sizeof err, &ec));
    assert_contains(err, "no crane 'Z'");
}

static void bad_scenario_names_the_file(void **state)
{
    (void)state;
    sv_config cfg;
    sv_config_defaults(&cfg);
    cfg.record = 0; /* unit tests leave no files behind */
    cfg.scenarios[cfg.n_scenarios++] = "no-such-file.json";
    char err[512];
    int ec;
    assert_null(sv_server_create(&cfg, NULL, err, sizeof err, &ec));
    assert_int_equal(ec, SV_EXIT_USAGE);
    assert_contains(err, "no-such-file.json");
}

/* The message sv_args_parse() refuses argv (NULL-terminated) with, valid until the next
 * call; fails the test when it takes it. */
static const char *refusal(sv_config *cfg, char **argv)
{
    static char err[256];
    int argc = 0;
    while (argv[argc])
        argc++;
    int rc = sv_args_parse(cfg, argc, argv, stdout, err, sizeof err);
    if (rc != -1)
        fail_msg("sv_args_parse(%s ...) returned %d, not -1", argv[1], rc);
    return err;
}

static void command_line_defaults_and_errors(void **state)
{
    (void)state;
    sv_config cfg;
    char err[256];
    sv_config_defaults(&cfg);
    assert_int_equal(cfg.port, 7771);
    char *ok[] = {"crane-server", "--port", "0",  "--scenario", "a.json",     "--scenario",
                  "b.json",       "--tick", "30", "--codes",    "signal=2222"};
    assert_int_equal(sv_args_parse(&cfg, 11, ok, stdout, err, sizeof err), 0);
    assert_int_equal(cfg.port, 0);
    assert_int_equal(cfg.n_scenarios, 2);
    assert_dbl_eq(cfg.tick_hz, 30);
    sv_config_defaults(&cfg);
    assert_contains(refusal(&cfg, (char *[]){"crane-server", "--port", "70000", NULL}), "--port");
    assert_string_equal(refusal(&cfg, (char *[]){"crane-server", "--tick", NULL}),
                        "--tick needs a value (see --help)");
    assert_string_equal(refusal(&cfg, (char *[]){"crane-server", "--frobnicate", NULL}),
                        "unknown option '--frobnicate' (see --help)");
    refusal(&cfg, (char *[]){"crane-server", "--codes", "boss=1234", NULL});
    /* ENet 1.3 is IPv4 only: an IPv6 address is refused, saying so. */
    assert_string_equal(refusal(&cfg, (char *[]){"crane-server", "--bind", "::1", NULL}),
                        "--bind: '::1' is an IPv6 address; ENet 1.3 speaks IPv4 only (bind "
                        "an IPv4 address, e.g. 127.0.0.1 or 0.0.0.0)");
    sv_config_defaults(&cfg);
    assert_int_equal(cfg.udp_batch, 1);
    char *batch_off[] = {"crane-server", "--udp-batch", "off"};
    assert_int_equal(sv_args_parse(&cfg, 3, batch_off, stdout, err, sizeof err), 0);
    assert_int_equal(cfg.udp_batch, 0);
    assert_contains(refusal(&cfg, (char *[]){"crane-server", "--udp-batch", "yes", NULL}),
                    "--udp-batch");
    /* The library and the admin code. */
    sv_config_defaults(&cfg);
    char *lib[] = {"crane-server", "--scenarios", "lib", "--codes", "admin=Boss42,signal=2222"};
    assert_int_equal(sv_args_parse(&cfg, 5, lib, stdout, err, sizeof err), 0);
    assert_string_equal(cfg.scenario_dir, "lib");
    char rest[64], admin[PROTO_CODE_LEN + 1];
    assert_int_equal(
        sv_args_split_admin("operator:TC1=1111,admin=Boss42,signal=2222", rest, sizeof rest, admin,
                            err, sizeof err),
        0);
    assert_string_equal(admin, "Boss42");
    assert_string_equal(rest, "operator:TC1=1111,signal=2222");
    assert_contains(refusal(&cfg, (char *[]){"crane-server", "--codes", "admin=12", NULL}),
                    "admin code '12' is not a code");
    assert_contains(
        refusal(&cfg, (char *[]){"crane-server", "--codes", "admin=1234,admin=5678", NULL}),
        "admin given twice");
}

/* getopt_long's conventions, as the client's and crane-sim's: --opt=VALUE, unique
 * abbreviations, "--" before operands; the refusals name the option. */
static void command_line_takes_opt_equals_value(void **state)
{
    (void)state;
    sv_config cfg;
    char err[256] = "";
    sv_config_defaults(&cfg);
    char *eq[] = {
        "crane-server",    "--port=0",  "--scenario=a.json",   "--scenario",        "b.json",
        "--udp-batch=off", "--tick=30", "--codes=signal=2222", "--data-dir=/tmp/x", "--max-cl=12",
        "--no-record"};
    int rc = sv_args_parse(&cfg, 11, eq, stdout, err, sizeof err);
    if (rc != 0)
        fprintf(stderr, "err: %s\n", err);
    assert_int_equal(rc, 0);
    assert_int_equal(cfg.port, 0);
    assert_int_equal(cfg.n_scenarios, 2);
    assert_string_equal(cfg.scenarios[0], "a.json");
    assert_string_equal(cfg.scenarios[1], "b.json");
    assert_int_equal(cfg.udp_batch, 0);
    assert_int_equal((int)cfg.tick_hz, 30);
    assert_string_equal(cfg.codes, "signal=2222");
    assert_string_equal(cfg.data_dir, "/tmp/x");
    assert_int_equal(cfg.max_clients, 12);
    assert_int_equal(cfg.record, 0);

    sv_config_defaults(&cfg);
    assert_string_equal(refusal(&cfg, (char *[]){"crane-server", "--port=70000", NULL}),
                        "--port: '70000' is not a port number (0-65535)");
    assert_string_equal(refusal(&cfg, (char *[]){"crane-server", "--tick=", NULL}),
                        "--tick: '' is not a rate in 1..1000 Hz");
    assert_string_equal(refusal(&cfg, (char *[]){"crane-server", "--port", NULL}),
                        "--port needs a value (see --help)");
    assert_string_equal(refusal(&cfg, (char *[]){"crane-server", "--frobnicate=1", NULL}),
                        "unknown option '--frobnicate=1' (see --help)");
    assert_string_equal(refusal(&cfg, (char *[]){"crane-server", "--no-record=yes", NULL}),
                        "--no-record takes no value (see --help)");
    assert_string_equal(refusal(&cfg, (char *[]){"crane-server", "--port", "0", "stray", NULL}),
                        "unexpected argument 'stray' (see --help)");
    /* Parsed again from the start: getopt_long's place is reset on every call. */
    sv_config_defaults(&cfg);
    char *again[] = {"crane-server", "--port=9"};
    assert_int_equal(sv_args_parse(&cfg, 2, again, stdout, err, sizeof err), 0);
    assert_int_equal(cfg.port, 9);
}

/* ------------------------------------------------------------------------------------------
 * Flood filter
 */
static void bucket_passes_the_burst_then_the_rate(void **state)
{
    (void)state;
    sv_limiter *l = malloc(sizeof *l);
    sv_limiter_init(l, 200, 400);
    int passed = 0;
    for (int i = 0; i < 1000; i++)
        passed += sv_limiter_allow(l, 42, 5000);
    assert_int_equal(passed, 400);
    /* 100 ms later: 20 more tokens. */
    passed = 0;
    for (int i = 0; i < 100; i++)
        passed += sv_limiter_allow(l, 42, 5100);
    assert_int_equal(passed, 20);
    /* Another source is not affected. */
    assert_true(sv_limiter_allow(l, 43, 5100));
    free(l);
}

static void flood_from_many_sources_leaves_a_steady_client_alone(void **state)
{
    (void)state;
    sv_limiter *l = malloc(sizeof *l);
    sv_limiter_init(l, 200, 400);
    uint64_t client = 0x7f000001ull << 16 | 5555;
    int client_dropped = 0;
    uint64_t key = 1;
    for (uint64_t t = 0; t < 5000; t++) {
        /* 100 spoofed sources per ms, each new, and the client at 120 datagrams/s. */
        for (int k = 0; k < 100; k++)
            sv_limiter_allow(l, key++, t);
        if (t % 8 == 0)
            client_dropped += !sv_limiter_allow(l, client, t);
    }
    assert_int_equal(client_dropped, 0);
    /* One source flooding alone is cut to its rate. */
    uint64_t flooder = 99;
    int passed = 0;
    for (uint64_t t = 10000; t < 11000; t++)
        for (int k = 0; k < 20; k++)
            passed += sv_limiter_allow(l, flooder, t);
    assert_le(passed, 400 + 200 + 1);
    assert_int_gt(l->dropped, 0);
    free(l);
}

static void zero_rate_passes_everything(void **state)
{
    (void)state;
    sv_limiter *l = malloc(sizeof *l);
    sv_limiter_init(l, 0, 0);
    int passed = 0;
    for (int i = 0; i < 10000; i++)
        passed += sv_limiter_allow(l, 1, 0);
    assert_int_equal(passed, 10000);
    free(l);
}

/* ------------------------------------------------------------------------------------------
 * Operator input and deadman, on a crane control alone
 */
static crane_def two_axis_crane(void)
{
    crane_def cd;
    memset(&cd, 0, sizeof cd);
    cd.n_axes = 2;
    cd.axes[0].kind = AXIS_REVOLUTE;
    cd.axes[1].kind = AXIS_HOIST;
    return cd;
}

static msg_input frames(int n, const uint32_t *seqs, const int16_t *hoist)
{
    msg_input m;
    memset(&m, 0, sizeof m);
    m.n_axes = 2;
    m.n_frames = (uint8_t)n;
    for (int i = 0; i < n; i++) {
        m.frames[i].seq = seqs[i];
        m.frames[i].lever[1] = hoist[i];
    }
    return m;
}

static void newest_frame_sets_the_levers_and_old_ones_are_stale(void **state)
{
    (void)state;
    crane_def cd = two_axis_crane();
    sv_crane_ctl c;
    sv_input_init(&c, &cd);
    sv_input_operator_joined(&c, 3, 0);
    sv_input_result r;
    msg_input m = frames(3, (uint32_t[]){12, 11, 10}, (int16_t[]){32767, 100, 200});
    assert_int_equal(sv_input_apply(&c, &m, 10, 0, &r), 0);
    assert_int_equal(r.applied, 3);
    assert_dbl_eq(c.lever[1], 1.0);
    assert_int_equal(c.last_seq, 12);
    /* The same message again: everything stale, nothing changes. */
    m.frames[0].lever[1] = -32767;
    assert_int_equal(sv_input_apply(&c, &m, 20, 0, &r), 0);
    assert_int_equal(r.applied, 0);
    assert_int_equal(r.stale, 3);
    assert_dbl_eq(c.lever[1], 1.0);
    /* A later message whose redundant frames overlap: only 13 and 14 are new. */
    m = frames(3, (uint32_t[]){14, 13, 12}, (int16_t[]){-16384, 0, 0});
    assert_int_equal(sv_input_apply(&c, &m, 30, 0, &r), 0);
    assert_int_equal(r.applied, 2);
    assert_int_equal(r.stale, 1);
    assert_lt(c.lever[1], -0.49);
    assert_gt(c.lever[1], -0.51);
    /* An older message arriving late changes nothing. */
    m = frames(1, (uint32_t[]){9}, (int16_t[]){32767});
    assert_int_equal(sv_input_apply(&c, &m, 40, 0, &r), 0);
    assert_int_equal(r.stale, 1);
    assert_lt(c.lever[1], 0);
}

static void sequence_numbers_wrap(void **state)
{
    (void)state;
    crane_def cd = two_axis_crane();
    sv_crane_ctl c;
    sv_input_init(&c, &cd);
    sv_input_operator_joined(&c, 0, 0);
    sv_input_result r;
    msg_input m = frames(1, (uint32_t[]){0xfffffffeu}, (int16_t[]){1});
    sv_input_apply(&c, &m, 0, 0, &r);
    m = frames(1, (uint32_t[]){1}, (int16_t[]){2});
    sv_input_apply(&c, &m, 0, 0, &r);
    assert_int_equal(r.applied, 1);
    assert_int_equal(c.last_seq, 1);
}

static void invalid_levers_and_axis_counts_are_refused(void **state)
{
    (void)state;
    crane_def cd = two_axis_crane();
    sv_crane_ctl c;
    sv_input_init(&c, &cd);
    sv_input_operator_joined(&c, 0, 0);
    sv_input_result r;
    msg_input m = frames(1, (uint32_t[]){5}, (int16_t[]){INT16_MIN});
    assert_int_equal(sv_input_apply(&c, &m, 0, 0, &r), 0);
    assert_int_equal(r.invalid, 1);
    assert_int_equal(r.applied, 0);
    assert_dbl_eq(c.lever[1], 0);
    m = frames(1, (uint32_t[]){6}, (int16_t[]){100});
    m.n_axes = 3;
    assert_int_equal(sv_input_apply(&c, &m, 0, 0, &r), SV_EINVAL);
}

static void deadman_trips_once_after_250_ms_and_clears_on_input(void **state)
{
    (void)state;
    crane_def cd = two_axis_crane();
    sv_crane_ctl c;
    sv_input_init(&c, &cd);
    sv_input_operator_joined(&c, 0, 1000);
    /* Not armed before the first input. */
    assert_int_equal(sv_input_deadman(&c, 5000), 0);
    sv_input_result r;
    msg_input m = frames(1, (uint32_t[]){1}, (int16_t[]){32767});
    sv_input_apply(&c, &m, 5000, 0, &r);
    assert_int_equal(sv_input_deadman(&c, 5249), 0);
    assert_int_equal(sv_input_deadman(&c, 5250), 1);
    assert_int_equal(sv_input_deadman(&c, 5300), 0); /* once */
    crane_input in;
    sv_input_fill(&c, &in);
    assert_dbl_eq(in.lever[1], 0);
    m = frames(1, (uint32_t[]){2}, (int16_t[]){32767});
    sv_input_apply(&c, &m, 6000, 0, &r);
    sv_input_fill(&c, &in);
    assert_dbl_eq(in.lever[1], 1.0);
    assert_int_equal(sv_input_deadman(&c, 6100), 0);
}

/* Ticked frames: seq, tick and hoist lever of each, newest first. */
/* A two-axis crane's control with its operator joined at time 0. */
static void joined_ctl(sv_crane_ctl *c)
{
    crane_def cd = two_axis_crane();
    sv_input_init(c, &cd);
    sv_input_operator_joined(c, 0, 0);
}

static msg_input ticked_frames(int n, const uint32_t *seqs, const uint32_t *ticks,
                               const int16_t *hoist)
{
    msg_input m = frames(n, seqs, hoist);
    m.ticked = 1;
    for (int i = 0; i < n; i++)
        m.frames[i].tick = ticks[i];
    return m;
}

/* The world's ticks from..to (inclusive) one step at a time, as the session's step loop
 * does; returns the SV_DUE_* bits of the last one and counts the deadman trips. */
static int run_ticks(sv_crane_ctl *c, uint32_t from, uint32_t to, int *trips)
{
    uint32_t before;
    int r = 0;
    for (uint32_t t = from; t <= to; t++) {
        r = sv_input_due(c, t, 30, &before);
        if (r & SV_DUE_DEADMAN)
            (*trips)++;
    }
    return r;
}

static void a_ticked_frame_waits_for_its_tick_however_early_it_came(void **state)
{
    (void)state;
    sv_crane_ctl c;
    joined_ctl(&c);
    sv_input_result r;
    /* At tick 90: frames for 100, 102 and 104, sent ahead. */
    msg_input m = ticked_frames(3, (uint32_t[]){3, 2, 1}, (uint32_t[]){104, 102, 100},
                                (int16_t[]){32767, 16384, -32767});
    assert_int_equal(sv_input_apply(&c, &m, 10, 90, &r), 0);
    assert_int_equal(r.applied, 3);
    assert_int_equal(c.q_n, 3);
    assert_dbl_eq(c.lever[1], 0); /* nothing yet */
    int trips = 0;
    assert_int_equal(run_ticks(&c, 90, 99, &trips), 0);
    assert_dbl_eq(c.lever[1], 0);
    assert_int_equal(run_ticks(&c, 100, 100, &trips), SV_DUE_APPLIED);
    assert_dbl_eq(c.lever[1], -1.0);
    assert_int_equal(run_ticks(&c, 101, 101, &trips), 0); /* 100's holds */
    assert_dbl_eq(c.lever[1], -1.0);
    run_ticks(&c, 102, 103, &trips);
    assert_near(c.lever[1], 16384 / 32767.0, 1e-12);
    run_ticks(&c, 104, 104, &trips);
    assert_dbl_eq(c.lever[1], 1.0);
    assert_int_equal(c.q_n, 0);
    /* A late frame (meant for a tick already past) is applied at the next step. */
    m = ticked_frames(1, (uint32_t[]){4}, (uint32_t[]){105}, (int16_t[]){-16384});
    sv_input_apply(&c, &m, 20, 110, &r);
    assert_int_equal(run_ticks(&c, 110, 110, &trips), SV_DUE_APPLIED);
    assert_near(c.lever[1], -16384 / 32767.0, 1e-12);
    assert_int_equal(trips, 0);
    /* What the operator's leaving logs: 4 frames applied, the last 5 ticks late. */
    assert_int_equal(c.n_due, 4);
    assert_int_equal(c.n_late, 1);
    assert_int_equal(c.late_max, 5);
    /* The arrival deadman does not watch ticked levers: the tick does. */
    c.deadman_ms = 250;
    assert_int_equal(sv_input_deadman(&c, 20 + 10000), 0);
}

static void ticked_levers_are_released_past_the_grace_and_return_with_a_frame(void **state)
{
    (void)state;
    sv_crane_ctl c;
    joined_ctl(&c);
    sv_input_result r;
    msg_input m = ticked_frames(1, (uint32_t[]){1}, (uint32_t[]){200}, (int16_t[]){32767});
    m.frames[0].switches = SIM_SW_LMI_BYPASS;
    sv_input_apply(&c, &m, 0, 200, &r);
    int trips = 0;
    /* The frame for 200 holds through 200 + 30 (the grace run_ticks passes). */
    run_ticks(&c, 200, 230, &trips);
    assert_int_equal(trips, 0);
    assert_dbl_eq(c.lever[1], 1.0);
    assert_int_equal(run_ticks(&c, 231, 231, &trips), SV_DUE_DEADMAN);
    run_ticks(&c, 232, 400, &trips);
    assert_int_equal(trips, 1); /* once */
    crane_input in;
    sv_input_fill(&c, &in);
    assert_dbl_eq(in.lever[1], 0);
    assert_int_equal(in.switches & SIM_SW_LMI_BYPASS, 0); /* the hands go off */
    /* A frame (late, for 395) brings the levers back. */
    m = ticked_frames(1, (uint32_t[]){2}, (uint32_t[]){395}, (int16_t[]){-32767});
    sv_input_apply(&c, &m, 0, 401, &r);
    assert_int_equal(run_ticks(&c, 401, 401, &trips), SV_DUE_APPLIED);
    sv_input_fill(&c, &in);
    assert_dbl_eq(in.lever[1], -1.0);
    assert_int_equal(c.deadman, 0);
}

static void ticked_frames_out_of_order_too_far_ahead_or_beyond_the_queue_are_refused(void **state)
{
    (void)state;
    crane_def cd = two_axis_crane();
    sv_crane_ctl c;
    sv_input_init(&c, &cd);
    sv_input_operator_joined(&c, 0, 0);
    c.ahead_ticks = 1000;
    sv_input_result r;
    msg_input m = ticked_frames(1, (uint32_t[]){1}, (uint32_t[]){500}, (int16_t[]){100});
    sv_input_apply(&c, &m, 0, 0, &r);
    assert_int_equal(r.applied, 1);
    /* A newer frame meant for an earlier tick. */
    m = ticked_frames(1, (uint32_t[]){2}, (uint32_t[]){499}, (int16_t[]){200});
    sv_input_apply(&c, &m, 0, 0, &r);
    assert_int_equal(r.invalid, 1);
    assert_int_equal(r.applied, 0);
    /* Further ahead than the deadman time (1000 ticks from tick 0): not taken, not counted
     * against the client, and its seq stays free for a resend once the world has come nearer. */
    m = ticked_frames(1, (uint32_t[]){3}, (uint32_t[]){1001}, (int16_t[]){200});
    sv_input_apply(&c, &m, 0, 0, &r);
    assert_int_equal(r.dropped, 1);
    assert_int_equal(r.invalid, 0);
    assert_int_equal(r.applied, 0);
    sv_input_apply(&c, &m, 0, 1, &r); /* the same at tick 1 */
    assert_int_equal(r.applied, 1);
    /* Fill the queue: the frame that finds it full is not taken, and its seq stays free. */
    uint32_t seq = 4;
    while (c.q_n < SV_INPUT_QUEUE) {
        m = ticked_frames(1, (uint32_t[]){seq}, (uint32_t[]){1001}, (int16_t[]){300});
        sv_input_apply(&c, &m, 0, 1, &r);
        assert_int_equal(r.applied, 1);
        seq++;
    }
    m = ticked_frames(1, (uint32_t[]){seq}, (uint32_t[]){1001}, (int16_t[]){400});
    sv_input_apply(&c, &m, 0, 1, &r);
    assert_int_equal(r.dropped, 1);
    assert_int_equal(r.applied, 0);
    assert_int_equal(c.last_seq, seq - 1);
    /* A frame without a tick: levers now, and nothing queued is left. */
    m = frames(1, (uint32_t[]){seq}, (int16_t[]){-32767});
    sv_input_apply(&c, &m, 0, 0, &r);
    assert_int_equal(r.applied, 1);
    assert_int_equal(c.q_n, 0);
    assert_dbl_eq(c.lever[1], -1.0);
    int trips = 0;
    assert_int_equal(run_ticks(&c, 0, 2000, &trips), 0);
    assert_int_equal(trips, 0);
    assert_dbl_eq(c.lever[1], -1.0);
}

static void operator_loss_halts_until_the_seat_is_retaken(void **state)
{
    (void)state;
    crane_def cd = two_axis_crane();
    sv_crane_ctl c;
    sv_input_init(&c, &cd);
    sv_input_operator_joined(&c, 0, 0);
    sv_input_operator_left(&c);
    crane_input in;
    sv_input_fill(&c, &in);
    assert_bits_set(in.switches, SIM_SW_HALT);
    sv_input_operator_joined(&c, 1, 10);
    sv_input_fill(&c, &in);
    assert_false(in.switches & SIM_SW_HALT);
}

static void faults_act_between_levers_and_world(void **state)
{
    (void)state;
    sv_crane_ctl c;
    joined_ctl(&c);
    sv_input_result r;
    msg_input m = frames(1, (uint32_t[]){1}, (int16_t[]){0});
    m.frames[0].lever[0] = 32767;
    sv_input_apply(&c, &m, 0, 0, &r);
    c.faults = SV_FAULT_HOIST_BRAKE | SV_FAULT_SLEW_JAM | SV_FAULT_LMI_FAIL;
    crane_input in;
    sv_input_fill(&c, &in);
    assert_dbl_eq(in.lever[0], 0);                   /* slew jammed */
    assert_dbl_eq(in.lever[1], SV_FAULT_CREEP);      /* hoist creeps down */
    assert_bits_set(in.switches, SIM_SW_LMI_BYPASS); /* LMI out of service */
}

static void a_slew_brake_that_fails_to_hold_creeps_the_way_it_last_turned(void **state)
{
    (void)state;
    sv_crane_ctl c;
    joined_ctl(&c);
    sv_input_result r;
    msg_input m = frames(1, (uint32_t[]){1}, (int16_t[]){0});
    m.frames[0].lever[0] = -16384; /* slewing the negative way */
    sv_input_apply(&c, &m, 0, 0, &r);
    c.faults = SV_FAULT_SLEW_BRAKE;
    crane_input in;
    sv_input_fill(&c, &in);
    assert_near(in.lever[0], -16384 / 32767.0, 1e-12); /* a held lever is the operator's */
    m = frames(1, (uint32_t[]){2}, (int16_t[]){0}); /* released */
    sv_input_apply(&c, &m, 10, 0, &r);
    sv_input_fill(&c, &in);
    assert_near(in.lever[0], -SV_FAULT_SLEW_CREEP, 1e-12);
    c.faults = 0;
    sv_input_fill(&c, &in);
    assert_near(in.lever[0], 0, 0); /* a holding brake: nothing moves */
}

/* ------------------------------------------------------------------------------------------
 * The server on a fake transport
 */
static void wrong_code_is_rejected_without_detail(void **state)
{
    fixture *fx = *state;
    join(fx, 0, "9999", "mallory");
    msg_reject r = last_reject(fx, 0);
    assert_int_equal(r.reason, REJECT_BAD_CODE);
    assert_string_equal(r.text, "wrong join code");
    assert_int_equal(fx->net.disconnected[0], 1);
    assert_int_equal(count_msgs(fx, 0, MSG_WELCOME), 0);
}

/* A guesser from one address: three wrong codes are answered REJECT_BAD_CODE at once; the
 * 4th makes it wait 1 s, in which even the right code from that address (another port) is
 * refused unheard with REJECT_RATE_LIMITED and the wait; a crew member at another address
 * joins meanwhile; after the wait the right code joins. Codes match however they are
 * typed ("k7q2m9xa" for "K7Q2-M9XA"). */
static void a_guessing_address_waits_and_the_crew_does_not(void **state)
{
    fixture *fx = make_fixture(SCENARIO, "operator:TC1=K7Q2-M9XA,observer=4444");
    *state = fx;
    for (int i = 0; i < 4; i++) {
        sv_server_on_connect(fx->srv, i, "10.0.0.66:5000", fx->now);
        send_hello(fx, i, PROTO_VERSION, "ZZZZ-ZZZZ", "mallory");
        assert_int_equal(last_reject(fx, i).reason, REJECT_BAD_CODE);
        sv_server_on_disconnect(fx->srv, i, fx->now);
    }
    sv_server_on_connect(fx->srv, 4, "10.0.0.66:5001", fx->now + 999);
    send_hello(fx, 4, PROTO_VERSION, "K7Q2-M9XA", "mallory");
    msg_reject r = last_reject(fx, 4);
    assert_int_equal(r.reason, REJECT_RATE_LIMITED);
    assert_string_equal(r.text, "too many wrong codes from this address: try again in 1 s");
    assert_int_equal(count_msgs(fx, 4, MSG_WELCOME), 0);
    sv_server_on_disconnect(fx->srv, 4, fx->now);

    sv_server_on_connect(fx->srv, 5, "10.0.0.7:6000", fx->now);
    send_hello(fx, 5, PROTO_VERSION, "4444", "crew");
    assert_int_equal(count_msgs(fx, 5, MSG_WELCOME), 1);

    fx->now += 1000;
    sv_server_on_connect(fx->srv, 6, "10.0.0.66:5002", fx->now);
    send_hello(fx, 6, PROTO_VERSION, "k7q2m9xa", "olga");
    assert_int_equal(count_msgs(fx, 6, MSG_WELCOME), 1);
    assert_int_equal(fx->srv->joins->wrong, 4);
    assert_int_equal(fx->srv->joins->refused, 1);
    teardown(state);
}

static void old_protocol_version_is_rejected(void **state)
{
    fixture *fx = *state;
    sv_server_on_connect(fx->srv, 0, "x", fx->now);
    send_hello(fx, 0, PROTO_VERSION - 1, "1111", "old"); /* the version before this one */
    msg_reject r = last_reject(fx, 0);
    assert_int_equal(r.reason, REJECT_VERSION);
    char want[96];
    snprintf(want, sizeof want, "protocol version %d not supported; this server accepts %d",
             PROTO_VERSION - 1, PROTO_VERSION);
    assert_string_equal(r.text, want); /* docs/protocol.md §2, "Versioning" */
    /* Issue 17 item 2: the version is read before the body, so a hello of another version
     * whose body is not this version's is still told about the version. */
    sv_server_on_connect(fx->srv, 1, "x", fx->now);
    const uint8_t v9[] = {0x43, 0x01, 0x09, 0x00, 0xff};
    sv_server_on_receive(fx->srv, 1, PROTO_CH_CONTROL, v9, sizeof v9, fx->now);
    r = last_reject(fx, 1);
    assert_int_equal(r.reason, REJECT_VERSION);
    assert_string_equal(r.text, "protocol version 9 not supported; this server accepts 8");
}

/* Issue 17 item 14: a display name that is not UTF-8 is repaired (U+FFFD) before it is
 * relayed, and one that grows past 32 bytes that way is cut on a character boundary. */
static void display_names_are_relayed_as_utf8(void **state)
{
    fixture *fx = *state;
    join(fx, 1, "2222", "sam");
    join(fx, 0, "1111", "ol\xff" "ga");
    msg_event ev;
    assert_int_equal(count_events(fx, 1, PEV_ROLE_JOINED, &ev), 2);
    assert_string_equal(ev.a, "ol\xef\xbf\xbd" "ga");
    sv_server_on_disconnect(fx->srv, 0, fx->now);
    char bad[PROTO_NAME_LEN + 1];
    memset(bad, 0xff, PROTO_NAME_LEN);
    bad[PROTO_NAME_LEN] = 0;
    join(fx, 2, "1111", bad);
    assert_int_equal(count_events(fx, 1, PEV_ROLE_JOINED, &ev), 3);
    assert_int_equal(strlen(ev.a), 30); /* ten U+FFFD of 3 bytes */
    for (int i = 0; i < 30; i += 3)
        assert_memory_equal(ev.a + i, "\xef\xbf\xbd", 3);
}

/* Issue 17 item 4: every message type has its channel (docs/protocol.md §1); on the other
 * one it is dropped and counted as bad, and a hello on the state channel is refused. */
static void a_message_on_the_wrong_channel_is_dropped_and_counted(void **state)
{
    fixture *fx = *state;
    sv_server_on_connect(fx->srv, 2, "127.0.0.1:40002", fx->now);
    msg_hello hh = {.version = PROTO_VERSION};
    snprintf(hh.code, sizeof hh.code, "2222");
    uint8_t hb[64];
    int hn = proto_encode_hello(hb, sizeof hb, &hh);
    sv_server_on_receive(fx->srv, 2, PROTO_CH_STATE, hb, (size_t)hn, fx->now);
    assert_int_equal(last_reject(fx, 2).reason, REJECT_MALFORMED);
    assert_string_equal(last_reject(fx, 2).text, "expected a hello on the control channel");

    join(fx, 0, "1111", "olga");
    join(fx, 1, "2222", "sam");
    msg_signal sg = {.signal = SIG_HOIST};
    uint8_t buf[PROTO_MAX_CLIENT_MSG];
    int n = proto_encode_signal(buf, sizeof buf, &sg);
    sv_server_on_receive(fx->srv, 1, PROTO_CH_STATE, buf, (size_t)n, fx->now);
    assert_int_equal(count_events(fx, 0, PEV_SIGNAL, NULL), 0);
    assert_int_equal(fx->srv->clients[1].n_bad, 1);
    msg_input m;
    memset(&m, 0, sizeof m);
    m.n_axes = (uint8_t)fx->srv->sessions[0]->sc->cranes[0].n_axes;
    m.n_frames = 1;
    m.frames[0].seq = 1;
    m.frames[0].lever[fx->srv->sessions[0]->crane[0].hoist_axis] = -32767;
    n = proto_encode_input(buf, sizeof buf, &m);
    sv_server_on_receive(fx->srv, 0, PROTO_CH_CONTROL, buf, (size_t)n, fx->now);
    const sv_session *s = fx->srv->sessions[0];
    assert_int_equal((int)lround(s->crane[0].lever[s->crane[0].hoist_axis] * 1000), 0);
    assert_int_equal(fx->srv->clients[0].n_bad, 1);
    /* On its own channel each works. */
    sv_server_on_receive(fx->srv, 0, PROTO_CH_STATE, buf, (size_t)n, fx->now);
    assert_int_equal((int)lround(s->crane[0].lever[s->crane[0].hoist_axis] * 1000), -1000);
    /* Issue 17 item 10, as issue 14 settles it: a switch bit the protocol does not define
     * (docs/protocol.md 4.4) is not masked off but refused: the encoder will not write it,
     * and an INPUT that carries one is malformed, counted, and changes nothing. */
    m.frames[0].seq = 2;
    m.frames[0].switches = 0xfffffff0u | SIM_SW_LMI_BYPASS;
    assert_int_equal(proto_encode_input(buf, sizeof buf, &m), PROTO_EINVAL);
    m.frames[0].switches = SIM_SW_LMI_BYPASS;
    n = proto_encode_input(buf, sizeof buf, &m);
    assert_int_gt(n, 0);
    assert_int_equal(buf[n - 1], SIM_SW_LMI_BYPASS); /* the last frame's switches, one byte */
    buf[n - 1] = 0x80; /* 0x40 is the horn */
    uint32_t before = s->crane[0].switches;
    sv_server_on_receive(fx->srv, 0, PROTO_CH_STATE, buf, (size_t)n, fx->now);
    assert_int_equal(fx->srv->clients[0].n_bad, 2);
    assert_int_equal(s->crane[0].switches, before);
    buf[n - 1] = SIM_SW_LMI_BYPASS;
    sv_server_on_receive(fx->srv, 0, PROTO_CH_STATE, buf, (size_t)n, fx->now);
    assert_int_equal(s->crane[0].switches, SIM_SW_LMI_BYPASS);
}

static void garbage_before_hello_is_refused(void **state)
{
    fixture *fx = *state;
    sv_server_on_connect(fx->srv, 0, "x", fx->now);
    uint8_t junk[] = {1, 2, 3};
    sv_server_on_receive(fx->srv, 0, 0, junk, sizeof junk, fx->now);
    assert_int_equal(last_reject(fx, 0).reason, REJECT_MALFORMED);
}

/* Issue 17 item 3 (docs/protocol.md §2 and §2.1): only the cookie reply answers an address
 * that has not proven itself, and it is never larger than the request; a peer that reaches
 * the server has connected with a cookie, so its REJECT carries the whole text however short
 * its first message was: 0 or 1 byte, a 6-byte hello of this version that does not decode, a
 * 4-byte hello of another version. The sizes are the document's REJECT layout (4.3: magic,
 * type, reason, str(127) with a one-byte length below 128), not the encoder's. */
static void a_short_first_message_gets_the_whole_reject_text(void **state)
{
    fixture *fx = *state;
    char other[64];
    snprintf(other, sizeof other, "protocol version %d not supported; this server accepts %d",
             PROTO_VERSION - 1, PROTO_VERSION);
    const struct {
        uint8_t msg[8];
        size_t len;
        int reason;
        const char *text;
    } cases[] = {
        {{0}, 0, REJECT_MALFORMED, "expected a hello"},
        {{0x43}, 1, REJECT_MALFORMED, "expected a hello"},
        {{0x43, MSG_HELLO, PROTO_VERSION & 0xff, PROTO_VERSION >> 8, 0x10, 'x'},
         6,
         REJECT_MALFORMED,
         "expected a hello"},
        {{0x43, MSG_HELLO, (PROTO_VERSION - 1) & 0xff, (PROTO_VERSION - 1) >> 8},
         4,
         REJECT_VERSION,
         other},
    };
    for (int c = 0; c < 4; c++) {
        int slot = c + 1;
        sv_server_on_connect(fx->srv, slot, "127.0.0.1:40001", fx->now);
        sv_server_on_receive(fx->srv, slot, PROTO_CH_CONTROL, cases[c].msg, cases[c].len, fx->now);
        assert_int_equal(count_msgs(fx, slot, MSG_REJECT), 1);
        const fake_msg *m = &fx->net.m[last_msg(fx, slot, MSG_REJECT)];
        msg_reject r = last_reject(fx, slot);
        assert_int_equal(r.reason, cases[c].reason);
        assert_string_equal(r.text, cases[c].text);
        size_t text_len = strlen(cases[c].text);
        assert_int_lt(text_len, 128);
        assert_int_equal(m->len, 4 + text_len);
        assert_int_gt(m->len, cases[c].len); /* larger than what the peer sent: allowed */
        assert_int_equal(fx->net.disconnected[slot], 1);
    }
}

static void operator_gets_a_welcome_with_the_scenario(void **state)
{
    fixture *fx = *state;
    join(fx, 0, "1111", "olga");
    int i = find_msg(fx, 0, MSG_WELCOME, 0);
    assert_int_ge(i, 0);
    msg_welcome w;
    assert_int_equal(proto_decode_welcome(fx->net.m[i].data, fx->net.m[i].len, &w), 0);
    assert_int_equal(w.role, ROLE_OPERATOR);
    assert_int_equal(w.crane, 0);
    assert_int_equal(w.session_id, 1);
    assert_int_equal(w.tick_hz, 60);
    assert_int_equal(w.snapshot_hz, 60);
    assert_int_equal(w.scenario_len, fx->srv->sessions[0]->json_len);
    msg_event ev;
    assert_int_equal(count_events(fx, 0, PEV_ROLE_JOINED, &ev), 1);
    assert_string_equal(ev.a, "olga");
    assert_string_equal(ev.b, "operator/TC1");
    assert_gt(find_msg(fx, 0, MSG_ROSTER, 0), i);
    /* A viewer gets the viewers' rate. */
    join(fx, 1, "4444", "otto");
    i = find_msg(fx, 1, MSG_WELCOME, 0);
    assert_int_equal(proto_decode_welcome(fx->net.m[i].data, fx->net.m[i].len, &w), 0);
    assert_int_equal(w.snapshot_hz, 20);
    assert_int_equal(w.crane, -1);
}

/* The operator code from a new connection takes the seat at once: the old holder gets
 * REJECT_TAKEN_OVER and a disconnect, the others seat_taken_over (a = the new name, b =
 * operator/TC1) and no operator_lost or role_left for the old one; the crane is not left
 * halted. A seat of several places that is full still refuses (REJECT_SEAT_TAKEN). */
static void the_same_code_from_a_new_connection_takes_the_seat_over(void **state)
{
    fixture *fx = *state;
    join(fx, 0, "1111", "olga");
    join(fx, 1, "2222", "sam");
    send_input(fx, 0, 1, 0.5, 0);
    join(fx, 2, "1111", "olga again");
    msg_reject r = last_reject(fx, 0);
    assert_int_equal(r.reason, REJECT_TAKEN_OVER);
    assert_string_equal(r.text, "your seat was taken over by a new connection");
    assert_int_equal(fx->net.disconnected[0], 1);
    msg_welcome w = first_welcome(fx, 2);
    assert_int_equal(w.role, ROLE_OPERATOR);
    assert_int_equal(w.crane, 0);
    msg_event ev;
    assert_int_equal(count_events(fx, 1, PEV_SEAT_TAKEN_OVER, &ev), 1);
    assert_string_equal(ev.a, "olga again");
    assert_string_equal(ev.b, "operator/TC1");
    assert_string_equal(proto_event_name(PEV_SEAT_TAKEN_OVER), "seat_taken_over");
    assert_int_equal(count_events(fx, 1, PEV_OPERATOR_LOST, NULL), 0);
    assert_int_equal(count_events(fx, 1, PEV_ROLE_LEFT, NULL), 0);
    assert_false(fx->srv->sessions[0]->crane[0].halted);
    assert_int_equal(fx->srv->sessions[0]->crane[0].operator_slot, 2);
    /* The old connection's late input moves nothing; the new one's does. */
    send_input(fx, 0, 2, -1.0, 0);
    const sv_session *s = fx->srv->sessions[0];
    int h = s->crane[0].hoist_axis;
    assert_int_equal((int)lround(s->crane[0].lever[h] * 1000), 0);
    send_input(fx, 2, 1, -1.0, 0);
    assert_int_equal((int)lround(s->crane[0].lever[h] * 1000), -1000);
    sv_server_on_disconnect(fx->srv, 0, fx->now);
    assert_int_equal(count_events(fx, 1, PEV_OPERATOR_LOST, NULL), 0);

    /* Observers: 8 places, the 9th is refused. */
    for (int k = 3; k < 11; k++)
        join(fx, k, "4444", "viewer");
    join(fx, 11, "4444", "ninth");
    assert_int_equal(last_reject(fx, 11).reason, REJECT_SEAT_TAKEN);
    for (int k = 3; k < 11; k++)
        assert_int_equal(count_msgs(fx, k, MSG_REJECT), 0);
}

static void operator_lost_and_seat_retaken_after_disconnect(void **state)
{
    fixture *fx = *state;
    join(fx, 0, "1111", "olga");
    join(fx, 1, "2222", "sam");
    sv_server_on_disconnect(fx->srv, 0, fx->now);
    msg_event ev;
    assert_int_equal(count_events(fx, 1, PEV_OPERATOR_LOST, &ev), 1);
    assert_string_equal(ev.a, "TC1");
    assert_int_equal(count_events(fx, 1, PEV_ROLE_LEFT, &ev), 1);
    assert_string_equal(ev.a, "olga");
    assert_true(fx->srv->sessions[0]->crane[0].halted);
    tick(fx, 3);
    /* The snapshot says there is no operator. */
    int i = find_msg(fx, 1, MSG_SNAPSHOT, 0);
    assert_int_ge(i, 0);
    msg_snapshot *snap = malloc(sizeof *snap);
    assert_int_equal(proto_decode_snapshot(fx->net.m[i].data, fx->net.m[i].len, NULL, snap), 0);
    assert_bits_set(snap->state.crane[0].flags, PROTO_CF_NO_OPERATOR);
    free(snap);

    join(fx, 3, "1111", "oscar");
    assert_int_ge(find_msg(fx, 3, MSG_WELCOME, 0), 0);
    assert_false(fx->srv->sessions[0]->crane[0].halted);
}

static void forged_input_from_a_signal_person_moves_nothing(void **state)
{
    fixture *fx = *state;
    join(fx, 0, "1111", "olga");
    join(fx, 1, "2222", "sam");
    const sv_session *s = fx->srv->sessions[0];
    for (uint32_t k = 1; k <= 30; k++) {
        send_input(fx, 1, k, -1.0, 0);
        tick(fx, 1);
    }
    assert_int_equal(fx->srv->clients[1].n_unauth, 30);
    assert_dbl_eq(s->crane[0].lever[s->crane[0].hoist_axis], 0);
    assert_int_equal(fx->srv->clients[1].state, SV_CL_JOINED);
    /* The operator's does move it. */
    send_input(fx, 0, 1, -1.0, 0);
    assert_lt(s->crane[0].lever[s->crane[0].hoist_axis], -0.99);
}

static void deadman_event_goes_to_everyone_once(void **state)
{
    fixture *fx = *state;
    join(fx, 0, "1111", "olga");
    join(fx, 1, "2222", "sam");
    send_input(fx, 0, 1, -1.0, 0);
    tick(fx, 30); /* 480 ms without input */
    msg_event ev;
    assert_int_equal(count_events(fx, 1, PEV_DEADMAN, &ev), 1);
    assert_string_equal(ev.a, "TC1");
    assert_int_equal(count_events(fx, 0, PEV_DEADMAN, NULL), 1);
}

static void signals_are_relayed_with_the_modifier(void **state)
{
    fixture *fx = *state;
    join(fx, 0, "1111", "olga");
    join(fx, 1, "2222", "sam");
    msg_signal sg = {.signal = SIG_HOIST, .move_slowly = 1};
    uint8_t buf[16];
    int n = proto_encode_signal(buf, sizeof buf, &sg);
    sv_server_on_receive(fx->srv, 1, 0, buf, (size_t)n, fx->now);
    msg_event ev;
    assert_int_equal(count_events(fx, 0, PEV_SIGNAL, &ev), 1);
    assert_string_equal(ev.a, "sam");
    assert_string_equal(ev.b, "HOIST MOVE_SLOWLY");
    assert_dbl_eq(ev.value, SIG_HOIST);
    /* The operator may not signal. */
    sv_server_on_receive(fx->srv, 0, 0, buf, (size_t)n, fx->now);
    assert_int_equal(count_events(fx, 1, PEV_SIGNAL, NULL), 1);
    assert_int_equal(fx->srv->clients[0].n_unauth, 1);
    /* Issue 17 item 17: signals are relayed as sent (docs/protocol.md section 8), the
     * modifier alone and with a stop too. */
    sg = (msg_signal){.signal = SIG_MOVE_SLOWLY};
    n = proto_encode_signal(buf, sizeof buf, &sg);
    sv_server_on_receive(fx->srv, 1, 0, buf, (size_t)n, fx->now);
    assert_int_equal(count_events(fx, 0, PEV_SIGNAL, &ev), 2);
    assert_string_equal(ev.b, "MOVE_SLOWLY");
    sg = (msg_signal){.signal = SIG_EMERGENCY_STOP, .move_slowly = 1};
    n = proto_encode_signal(buf, sizeof buf, &sg);
    sv_server_on_receive(fx->srv, 1, 0, buf, (size_t)n, fx->now);
    assert_int_equal(count_events(fx, 0, PEV_SIGNAL, &ev), 3);
    assert_string_equal(ev.b, "EMERGENCY_STOP MOVE_SLOWLY");
    /* A signal to one crane names it; to a crane the session does not have (it has one) it
     * is refused as a bad message, not relayed. */
    sg = (msg_signal){.signal = SIG_LOWER, .move_slowly = 1, .addressed = 1, .crane = 0};
    n = proto_encode_signal(buf, sizeof buf, &sg);
    sv_server_on_receive(fx->srv, 1, 0, buf, (size_t)n, fx->now);
    assert_int_equal(count_events(fx, 0, PEV_SIGNAL, &ev), 4);
    assert_string_equal(ev.b, "LOWER MOVE_SLOWLY to TC1");
    assert_int_equal(ev.value, SIG_LOWER);
    uint64_t bad = fx->srv->clients[1].n_bad;
    sg.crane = 1;
    n = proto_encode_signal(buf, sizeof buf, &sg);
    sv_server_on_receive(fx->srv, 1, 0, buf, (size_t)n, fx->now);
    assert_int_equal(count_events(fx, 0, PEV_SIGNAL, NULL), 4);
    assert_int_equal(fx->srv->clients[1].n_bad, bad + 1);
}

static void send_icmd(fixture *fx, int slot, msg_instructor m)
{
    uint8_t buf[64];
    int n = proto_encode_instructor(buf, sizeof buf, &m);
    assert_int_gt(n, 0);
    sv_server_on_receive(fx->srv, slot, 0, buf, (size_t)n, fx->now);
}

/* Issue 17 item 9 (docs/protocol.md 6.4): once a viewer has acknowledged the paused state,
 * every snapshot it gets is full (same tick, no older baseline), every 250 ms. */
static void while_paused_every_snapshot_is_full(void **state)
{
    fixture *fx = *state;
    join(fx, 1, "4444", "vera");
    join(fx, 2, "3333", "ines");
    tick(fx, 20);
    send_icmd(fx, 2, (msg_instructor){.cmd = ICMD_PAUSE});
    tick(fx, 10);
    uint32_t t0 = sv_session_tick_now(fx->srv->sessions[0]);
    msg_ack a = {.ack_tick = t0};
    uint8_t buf[16];
    int n = proto_encode_ack(buf, sizeof buf, &a);
    sv_server_on_receive(fx->srv, 1, PROTO_CH_STATE, buf, (size_t)n, fx->now);
    fake_clear(&fx->net);
    tick(fx, 63); /* 1,008 ms */
    msg_snapshot *snap = malloc(sizeof *snap);
    int full = 0, all = 0;
    for (int i = -1; next_msg(fx, 1, MSG_SNAPSHOT, &i);) {
        const fake_msg *m = &fx->net.m[i];
        all++;
        /* Without a baseline only a full snapshot decodes. */
        if (proto_decode_snapshot(m->data, m->len, NULL, snap) == 0 && snap->baseline_tick == 0 &&
            snap->tick == t0)
            full++;
    }
    free(snap);
    assert_int_equal(full, all);
    assert_in_range(all, 3, 4); /* one at the first tick 250 ms after the last: 256 ms apart */
}

static void only_the_instructor_pauses_and_pause_stops_the_clock(void **state)
{
    fixture *fx = *state;
    join(fx, 0, "1111", "olga");
    join(fx, 2, "3333", "ines");
    send_icmd(fx, 0, (msg_instructor){.cmd = ICMD_PAUSE});
    assert_int_equal(fx->srv->clients[0].n_unauth, 1);
    assert_false(fx->srv->sessions[0]->paused);
    send_icmd(fx, 2, (msg_instructor){.cmd = ICMD_PAUSE});
    assert_int_equal(fx->srv->sessions[0]->paused, 1);
    uint32_t t0 = sv_session_tick_now(fx->srv->sessions[0]);
    tick(fx, 10);
    assert_int_equal(sv_session_tick_now(fx->srv->sessions[0]), t0);
    msg_event ev;
    assert_int_equal(count_events(fx, 0, PEV_PAUSED, &ev), 1);
    assert_string_equal(ev.a, "ines");
    send_icmd(fx, 2, (msg_instructor){.cmd = ICMD_RESUME});
    tick(fx, 10);
    assert_int_equal(sv_session_tick_now(fx->srv->sessions[0]), t0 + 20);
    send_icmd(fx, 2, (msg_instructor){.cmd = ICMD_RESET});
    assert_int_equal(count_events(fx, 0, PEV_RESET, NULL), 1);
    tick(fx, 1);
    assert_int_equal(sv_session_tick_now(fx->srv->sessions[0]), t0 + 22); /* never backwards */
    assert_lt(world_get_state(fx->srv->sessions[0]->w)->t, 0.02);
    /* Hidden (the default): the instructor is told, the operator is not. */
    send_icmd(fx, 2, (msg_instructor){.cmd = ICMD_FAULT, .fault = FAULT_SLEW_JAM, .crane = 0});
    assert_int_equal(fx->srv->sessions[0]->crane[0].faults & SV_FAULT_SLEW_JAM, SV_FAULT_SLEW_JAM);
    assert_int_equal(count_events(fx, 0, PEV_FAULT, &ev), 0);
    assert_int_equal(count_events(fx, 2, PEV_FAULT, &ev), 1);
    assert_string_equal(ev.b, "slew_jam");
    assert_dbl_eq(ev.point.x, 0);
    /* Announced: everyone is told, and the event says so. */
    send_icmd(fx, 2,
              (msg_instructor){.cmd = ICMD_FAULT, .fault = FAULT_HOIST_BRAKE, .crane = 0,
                               .announced = 1});
    assert_int_equal(count_events(fx, 0, PEV_FAULT, &ev), 1);
    assert_string_equal(ev.b, "hoist_brake");
    assert_dbl_eq(ev.point.x, 1);
    send_icmd(fx, 2, (msg_instructor){.cmd = ICMD_FAULT, .fault = FAULT_CLEAR, .crane = -1});
    assert_int_equal(fx->srv->sessions[0]->crane[0].faults, 0);
    send_icmd(fx, 2, (msg_instructor){.cmd = ICMD_SET_WIND, .wind = {12, 1.5f, 0, 0}});
    assert_int_equal(count_events(fx, 0, PEV_WIND_SET, &ev), 1);
    assert_gt(ev.value, 11.9);
    assert_lt(ev.value, 12.1);
    /* Issue 17 item 7: the direction rides in the point's x, whose wire unit is the
     * millimetre: 1.5 rad is the integer 1500 (milliradians), read back as 1.5. */
    assert_int_equal((int)lround(ev.point.x * 1000), 1500);
    send_icmd(fx, 2, (msg_instructor){.cmd = ICMD_END});
    assert_int_equal(count_events(fx, 0, PEV_SESSION_ENDED, NULL), 1);
    assert_int_equal(last_reject(fx, 0).reason, REJECT_SESSION_ENDED);
    assert_int_equal(last_reject(fx, 2).reason, REJECT_SESSION_ENDED);
    assert_int_equal(fx->srv->sessions[0]->n_members, 0);
}

/* The snapshots' wind is the anemometer: s0's 2 m/s with its sinusoidal gust of 1 m/s every
 * 8 s (docs/scenario-format.md: amp (0.7 sin phi + 0.3 sin(2.618 phi + 1)), phi = 2 pi t / T),
 * sampled at each whole second of simulated time and held in between. */
static void snapshots_carry_the_anemometer_sampled_once_a_second(void **state)
{
    fixture *fx = *state;
    join(fx, 3, "4444", "otto");
    fake_clear(&fx->net);
    tick(fx, 60 * 5);
    msg_snapshot *snap = malloc(sizeof *snap);
    assert_non_null(snap);
    int n = 0, changes = 0, prev = -1;
    uint32_t first = 0;
    for (int i = -1; next_msg(fx, 3, MSG_SNAPSHOT, &i);) {
        assert_int_equal(proto_decode_snapshot(fx->net.m[i].data, fx->net.m[i].len, NULL, snap), 0);
        /* After the join's second, the sample is the one at the first step of the second
         * the tick is in (120 steps a second, 2 a server tick, so it falls on it). */
        uint32_t tick = snap->state.tick;
        if (n == 0)
            first = tick;
        if (tick / 120 > first / 120) {
            double ts = (double)(tick - tick % 120) / 120.0;
            double ph = 2 * M_PI * ts / 8.0;
            double want = 2.0 + 1.0 * (0.7 * sin(ph) + 0.3 * sin(2.618 * ph + 1.0));
            assert_near(snap->state.wind_dmps / 10.0, want, 0.05 + 1e-9);
        }
        if (prev >= 0 && snap->state.wind_dmps != prev)
            changes++;
        prev = snap->state.wind_dmps;
        n++;
    }
    free(snap);
    /* 5 s of 20 Hz snapshots whose wind changed at most once a second. */
    assert_in_range(n, 90, 101);
    assert_in_range(changes, 2, 5);
}

/* The wind (m/s, centi-degrees) of the newest snapshot sent to slot since the last
 * fake_clear; fails the test when there is none. */
static void newest_wind(const fixture *fx, int slot, double *mps, int *cdeg)
{
    int i = last_msg(fx, slot, MSG_SNAPSHOT);
    if (i < 0)
        fail_msg("no snapshot sent to slot %d", slot);
    msg_snapshot *snap = malloc(sizeof *snap);
    assert_non_null(snap);
    /* Nothing acknowledged: every snapshot is full and decodes without a baseline. */
    assert_int_equal(proto_decode_snapshot(fx->net.m[i].data, fx->net.m[i].len, NULL, snap), 0);
    *mps = snap->state.wind_dmps / 10.0;
    *cdeg = snap->state.wind_dir_cdeg;
    free(snap);
}

/* Issue 17 item 8 (docs/protocol.md section 5, wind_dmps: the anemometer, the whole wind,
 * mean and gusts, sampled once a second and at once when the wind is set). An instructor
 * sets 12 m/s towards 1.5 rad without a sinusoidal gust: the next snapshot reads 12.0 m/s
 * and 85.94 deg (1.5 rad). A discrete gust of 8 m/s (rise 0.5 s, 6 s long,
 * docs/scenario-format.md) adds its peak while held: 20.0 m/s, neither the steady 12 nor the
 * gust's 8, and 12.0 again once it is over. */
static void the_snapshot_wind_is_steady_plus_gust(void **state)
{
    fixture *fx = *state;
    join(fx, 1, "4444", "otto");
    join(fx, 2, "3333", "ines");
    tick(fx, 30);
    send_icmd(fx, 2, (msg_instructor){.cmd = ICMD_SET_WIND, .wind = {12, 1.5f, 0, 0}});
    fake_clear(&fx->net);
    tick(fx, 3); /* a viewer's snapshot is due every third tick at 20 Hz */
    double mps;
    int cdeg;
    newest_wind(fx, 1, &mps, &cdeg);
    assert_near(mps, 12.0, 0.05 + 1e-9);
    assert_in_range(cdeg, 8593, 8595); /* 1.5 rad = 85.9437 deg */
    send_icmd(fx, 2,
              (msg_instructor){.cmd = ICMD_SET_GUST,
                               .gust_kind = PROTO_GUST_DISCRETE,
                               .gust = {8, 0.5f, 6}});
    fake_clear(&fx->net);
    tick(fx, 3); /* at once: the gust has just started (0 m/s of it) */
    newest_wind(fx, 1, &mps, &cdeg);
    assert_near(mps, 12.0, 0.05 + 1e-9);
    fake_clear(&fx->net);
    /* 2.5 s on: the newest whole-second sample is 1.5..2.5 s into the gust, held at peak. */
    tick(fx, 156);
    newest_wind(fx, 1, &mps, &cdeg);
    assert_near(mps, 20.0, 0.05 + 1e-9);
    assert_in_range(cdeg, 8593, 8595); /* a gust changes the speed, not the direction */
    fake_clear(&fx->net);
    /* 8.5 s after its start the newest sample is past its 6 s. */
    tick(fx, 375);
    newest_wind(fx, 1, &mps, &cdeg);
    assert_near(mps, 12.0, 0.05 + 1e-9);
}

/* The newest MSG_SESSION_INFO of session `id` sent to slot, decoded into *out; 0 if none. */
static int session_info(const fixture *fx, int slot, uint32_t id, msg_session_info *out)
{
    int found = 0;
    for (int i = -1; next_msg(fx, slot, MSG_SESSION_INFO, &i);) {
        const fake_msg *m = &fx->net.m[i];
        msg_session_info si;
        assert_int_equal(proto_decode_session_info(m->data, m->len, &si), 0);
        if (si.session_id == id) {
            *out = si;
            found = 1;
        }
    }
    return found;
}

static void the_admin_opens_lists_and_ends_sessions_and_nobody_else_can(void **state)
{
    (void)state;
    fixture *fx = make_fixture(SCENARIO, CODES ",admin=9999");
    join(fx, 0, "1111", "olga");
    join(fx, 2, "3333", "ines");
    join(fx, 5, "9999", "boss");
    /* The admin's welcome is the lobby: session 0, no scenario. */
    int w = find_msg(fx, 5, MSG_WELCOME, 0);
    assert_int_ge(w, 0);
    msg_welcome wel;
    assert_int_equal(proto_decode_welcome(fx->net.m[w].data, fx->net.m[w].len, &wel), 0);
    assert_int_equal(wel.session_id, PROTO_LOBBY_SESSION);
    assert_int_equal(wel.scenario_len, 0);
    assert_int_equal(fx->srv->clients[5].admin, 1);
    /* A wrong admin code is a wrong join code. */
    join(fx, 6, "9998", "guess");
    assert_int_equal(last_reject(fx, 6).reason, REJECT_BAD_CODE);

    /* The session's instructor and its operator cannot open one. */
    msg_instructor open = {.cmd = ICMD_OPEN_SESSION, .crane = -1, .scenario = "s0-tower-lift.json"};
    send_icmd(fx, 2, open);
    send_icmd(fx, 0, open);
    assert_int_equal(fx->srv->clients[2].n_unauth, 1);
    assert_int_equal(fx->srv->clients[0].n_unauth, 1);
    assert_int_equal(fx->srv->n_sessions, 1);

    /* The admin lists the library and opens a session from it: its codes come back. */
    send_icmd(fx, 5, (msg_instructor){.cmd = ICMD_LIST_SCENARIOS, .crane = -1});
    int l = find_msg(fx, 5, MSG_SCENARIO_LIST, 0);
    assert_int_ge(l, 0);
    static msg_scenario_list lib;
    assert_int_equal(proto_decode_scenario_list(fx->net.m[l].data, fx->net.m[l].len, &lib), 0);
    int have_s0 = 0;
    for (int i = 0; i < lib.n; i++)
        have_s0 |= strcmp(lib.e[i].file, "s0-tower-lift.json") == 0;
    assert_int_equal(have_s0, 1);
    send_icmd(fx, 5, open);
    assert_int_equal(fx->srv->n_sessions, 2);
    msg_session_info si;
    assert_int_equal(session_info(fx, 5, 2, &si), 1);
    assert_int_equal(si.seat[0].role, ROLE_OPERATOR);
    assert_string_equal(si.seat[0].crane, "TC1");
    assert_int_equal(sv_session_find_code(fx->srv->sessions[1], si.seat[0].code), 0);
    tick(fx, 1);

    /* An instructor's list: every session's seats and holders, without codes. */
    uint8_t buf[16];
    int n = proto_encode_list_request(buf, sizeof buf);
    sv_server_on_receive(fx->srv, 2, PROTO_CH_CONTROL, buf, (size_t)n, fx->now);
    assert_int_equal(session_info(fx, 2, 1, &si), 1);
    assert_string_equal(si.seat[0].code, "");
    assert_int_equal(si.state, PROTO_SESSION_RUNNING);
    assert_int_equal(si.n_holders, 2);
    assert_string_equal(si.holder[0].name, "olga");
    assert_int_equal(si.seat[si.holder[0].seat].role, ROLE_OPERATOR);
    assert_string_equal(si.holder[1].name, "ines");
    assert_int_equal(si.seat[si.holder[1].seat].role, ROLE_INSTRUCTOR);
    /* ... and the admin's, with them. */
    sv_server_on_receive(fx->srv, 5, PROTO_CH_CONTROL, buf, (size_t)n, fx->now);
    assert_int_equal(session_info(fx, 5, 1, &si), 1);
    assert_string_equal(si.seat[0].code, "1111");

    /* Ending: not by the instructor, by the admin; the session's members are let go. */
    send_icmd(fx, 2, (msg_instructor){.cmd = ICMD_END_SESSION, .session_id = 1, .crane = -1});
    assert_int_equal(fx->srv->sessions[0]->active, 1);
    send_icmd(fx, 5, (msg_instructor){.cmd = ICMD_END_SESSION, .session_id = 1, .crane = -1});
    assert_int_equal(fx->srv->sessions[0]->active, 0);
    assert_int_equal(last_reject(fx, 0).reason, REJECT_SESSION_ENDED);
    assert_int_equal(fx->srv->clients[5].state, SV_CL_JOINED); /* the admin stays */
    fake_clear(&fx->net);
    sv_server_destroy(fx->srv);
    free(fx);
}

static void events_reach_every_member_once_in_order(void **state)
{
    fixture *fx = *state;
    join(fx, 0, "1111", "olga");
    join(fx, 1, "2222", "sam");
    join(fx, 2, "3333", "ines");
    for (int slot = 0; slot < 3; slot++) {
        uint32_t last = 0;
        for (int i = -1; next_msg(fx, slot, MSG_EVENT, &i);) {
            msg_event ev = event_at(fx, i);
            assert_gt(ev.seq, last);
            last = ev.seq;
        }
        assert_int_gt(last, 0);
    }
    /* Everyone saw sam's and ines's joins. */
    assert_int_equal(count_events(fx, 0, PEV_ROLE_JOINED, NULL), 3);
    assert_int_equal(count_events(fx, 1, PEV_ROLE_JOINED, NULL), 2);
}

static void snapshots_at_each_rate_and_deltas_after_an_ack(void **state)
{
    fixture *fx = *state;
    join(fx, 0, "1111", "olga");
    join(fx, 1, "4444", "otto");
    fake_clear(&fx->net);
    tick(fx, 30);
    assert_int_equal(count_msgs(fx, 0, MSG_SNAPSHOT), 30);
    assert_int_equal(count_msgs(fx, 1, MSG_SNAPSHOT), 10);
    for (int i = -1; next_msg(fx, -1, MSG_SNAPSHOT, &i);) {
        const fake_msg *m = &fx->net.m[i];
        assert_le(m->len, PROTO_MAX_SNAPSHOT);
        assert_int_equal(m->channel, PROTO_CH_STATE);
        uint32_t base = 1;
        assert_int_equal(proto_snapshot_baseline(m->data, m->len, &base), 0);
        assert_int_equal(base, 0); /* nothing acknowledged yet: full */
    }
    /* Acknowledge the last snapshot the viewer got; the next one is a delta against it. */
    int last = last_msg(fx, 1, MSG_SNAPSHOT);
    assert_int_ge(last, 0);
    msg_snapshot *snap = malloc(sizeof *snap);
    assert_int_equal(proto_decode_snapshot(fx->net.m[last].data, fx->net.m[last].len, NULL, snap),
                     0);
    uint32_t acked = snap->tick;
    free(snap);
    msg_ack a = {.ack_tick = acked};
    uint8_t buf[16];
    int n = proto_encode_ack(buf, sizeof buf, &a);
    sv_server_on_receive(fx->srv, 1, PROTO_CH_STATE, buf, (size_t)n, fx->now);
    /* A tick never sent to this client is not taken. */
    a.ack_tick = acked + 1;
    n = proto_encode_ack(buf, sizeof buf, &a);
    sv_server_on_receive(fx->srv, 1, PROTO_CH_STATE, buf, (size_t)n, fx->now);
    assert_int_equal(fx->srv->clients[1].acked_tick, acked);
    fake_clear(&fx->net);
    /* The world is at rest and the client has its state: the next snapshot is the idle
     * keep-alive, due within SV_IDLE_SNAPSHOT_MS (docs/protocol.md 6.4). */
    tick(fx, SV_IDLE_SNAPSHOT_MS / 16 + 2);
    int i = find_msg(fx, 1, MSG_SNAPSHOT, 0);
    assert_int_ge(i, 0);
    uint32_t base = 0;
    assert_int_equal(proto_snapshot_baseline(fx->net.m[i].data, fx->net.m[i].len, &base), 0);
    assert_int_equal(base, acked);
}

static void garbage_gets_a_peer_kicked(void **state)
{
    fixture *fx = *state;
    join(fx, 0, "1111", "olga");
    join(fx, 1, "2222", "sam");
    uint8_t junk[] = {PROTO_MAGIC, 77, 1, 2};
    for (int i = 0; i < SV_BAD_LIMIT; i++)
        sv_server_on_receive(fx->srv, 1, 0, junk, sizeof junk, fx->now);
    assert_int_equal(fx->srv->clients[1].state, SV_CL_JOINED);
    sv_server_on_receive(fx->srv, 1, 0, junk, sizeof junk, fx->now);
    assert_int_equal(last_reject(fx, 1).reason, REJECT_KICKED);
    assert_int_equal(fx->srv->clients[1].n_bad, SV_BAD_LIMIT + 1);
    assert_int_equal(count_events(fx, 0, PEV_ROLE_LEFT, NULL), 1);
}

/* Issue 17 item 15 (docs/protocol.md §10, docs/server.md "Authority and input checks"):
 * bad messages are counted in windows of 10 s, each starting at the first bad message after
 * the previous window ended; the 51st in one window kicks, 50 do not. The numbers are the
 * documents', not SV_BAD_LIMIT: sam's 50 over 9 s keep the seat and the 51st at 10.000 s
 * kicks it; ines's 51st at 10.001 s opens a new window, where the 51st kicks again; otto's
 * messages of 513 bytes (one over PROTO_MAX_CLIENT_MSG) are bad ones too. */
static void the_51st_bad_message_in_10_s_kicks_and_the_50th_does_not(void **state)
{
    fixture *fx = *state;
    join(fx, 1, "2222", "sam");
    join(fx, 2, "3333", "ines");
    join(fx, 3, "4444", "otto");
    uint8_t junk[] = {PROTO_MAGIC, 77, 1, 2};
    uint64_t t0 = fx->now;
    for (int i = 0; i < 50; i++) {
        uint64_t t = t0 + (uint64_t)i * 9000 / 49; /* 0 .. 9 s */
        sv_server_on_receive(fx->srv, 1, PROTO_CH_CONTROL, junk, sizeof junk, t);
        sv_server_on_receive(fx->srv, 2, PROTO_CH_CONTROL, junk, sizeof junk, t);
    }
    assert_int_equal(fx->srv->clients[1].state, SV_CL_JOINED);
    assert_int_equal(fx->srv->clients[2].state, SV_CL_JOINED);
    assert_int_equal(count_msgs(fx, 1, MSG_REJECT), 0);
    sv_server_on_receive(fx->srv, 1, PROTO_CH_CONTROL, junk, sizeof junk, t0 + 10000);
    msg_reject r = last_reject(fx, 1);
    assert_int_equal(r.reason, REJECT_KICKED);
    assert_string_equal(r.text, "too many malformed messages");
    assert_int_equal(fx->net.disconnected[1], 1);
    sv_server_on_receive(fx->srv, 2, PROTO_CH_CONTROL, junk, sizeof junk, t0 + 10001);
    assert_int_equal(fx->srv->clients[2].state, SV_CL_JOINED);
    assert_int_equal(fx->srv->clients[2].n_bad, 51);
    for (int i = 0; i < 49; i++)
        sv_server_on_receive(fx->srv, 2, PROTO_CH_CONTROL, junk, sizeof junk, t0 + 12000);
    assert_int_equal(fx->srv->clients[2].state, SV_CL_JOINED); /* 50 in the second window */
    sv_server_on_receive(fx->srv, 2, PROTO_CH_CONTROL, junk, sizeof junk, t0 + 12000);
    assert_int_equal(last_reject(fx, 2).reason, REJECT_KICKED);
    assert_int_equal(fx->net.disconnected[2], 1);

    static uint8_t big[PROTO_MAX_CLIENT_MSG + 1];
    msg_ack a = {.ack_tick = 1};
    assert_int_gt(proto_encode_ack(big, sizeof big, &a), 0); /* an ACK with trailing zeros */
    for (int i = 0; i < 50; i++)
        sv_server_on_receive(fx->srv, 3, PROTO_CH_STATE, big, sizeof big, t0 + 13000);
    assert_int_equal(fx->srv->clients[3].state, SV_CL_JOINED);
    assert_int_equal(fx->srv->clients[3].n_bad, 50);
    sv_server_on_receive(fx->srv, 3, PROTO_CH_STATE, big, sizeof big, t0 + 13000);
    assert_int_equal(last_reject(fx, 3).reason, REJECT_KICKED);
    assert_int_equal(fx->net.disconnected[3], 1);
}

static void garbage_spread_over_time_is_only_counted(void **state)
{
    fixture *fx = *state;
    join(fx, 1, "2222", "sam");
    uint8_t junk[] = {0, 0};
    for (int i = 0; i < 200; i++) {
        sv_server_on_receive(fx->srv, 1, 0, junk, sizeof junk, fx->now);
        fx->now += 1000; /* one a second */
    }
    assert_int_equal(fx->srv->clients[1].state, SV_CL_JOINED);
    assert_int_equal(fx->srv->clients[1].n_bad, 200);
}

static void silent_peer_is_dropped_after_the_hello_timeout(void **state)
{
    fixture *fx = *state;
    sv_server_on_connect(fx->srv, 4, "x", fx->now);
    tick(fx, 100); /* 1.6 s */
    assert_int_equal(fx->net.disconnected[4], 0);
    tick(fx, 250); /* 5.6 s */
    assert_int_equal(fx->net.disconnected[4], 1);
}

static void instructor_lists_sessions_and_watches_another_one(void **state)
{
    fixture *fx = make_server_fixture((const char *[]){SCENARIO, TANDEM, NULL}, CODES, NULL);
    *state = fx;
    join(fx, 0, "3333", "ines");
    join(fx, 1, "2222", "sam");
    uint8_t buf[16];
    int n = proto_encode_list_request(buf, sizeof buf);
    sv_server_on_receive(fx->srv, 1, 0, buf, (size_t)n, fx->now); /* not an instructor */
    assert_int_equal(fx->srv->clients[1].n_unauth, 1);
    sv_server_on_receive(fx->srv, 0, 0, buf, (size_t)n, fx->now);
    int i = find_msg(fx, 0, MSG_SESSION_LIST, 0);
    assert_int_ge(i, 0);
    msg_session_list l;
    assert_int_equal(proto_decode_session_list(fx->net.m[i].data, fx->net.m[i].len, &l), 0);
    assert_int_equal(l.n, 2);
    assert_int_equal(l.s[1].session_id, 2);

    send_icmd(fx, 0, (msg_instructor){.cmd = ICMD_JOIN, .session_id = 2});
    i = find_msg(fx, 0, MSG_WELCOME, i);
    assert_int_ge(i, 0);
    msg_welcome w;
    assert_int_equal(proto_decode_welcome(fx->net.m[i].data, fx->net.m[i].len, &w), 0);
    assert_int_equal(w.session_id, 2);
    assert_int_equal(w.role, ROLE_INSTRUCTOR);
    assert_int_equal(count_events(fx, 1, PEV_ROLE_LEFT, NULL), 1);
    send_icmd(fx, 0, (msg_instructor){.cmd = ICMD_PAUSE});
    assert_true(fx->srv->sessions[1]->paused);
    assert_false(fx->srv->sessions[0]->paused);
    /* A session that does not exist. */
    send_icmd(fx, 0, (msg_instructor){.cmd = ICMD_JOIN, .session_id = 9});
    assert_int_equal(fx->srv->clients[0].n_bad, 1);
    teardown(state);
}

static void shutdown_tells_everyone(void **state)
{
    fixture *fx = *state;
    join(fx, 0, "1111", "olga");
    join(fx, 1, "2222", "sam");
    sv_server_shutdown(fx->srv);
    assert_int_equal(count_events(fx, 0, PEV_SESSION_ENDED, NULL), 1);
    assert_int_equal(last_reject(fx, 1).reason, REJECT_SHUTDOWN);
    assert_int_equal(fx->net.disconnected[0], 1);
}

/* ------------------------------------------------------------------------------------------
 * ENet's allocator (sv_pool.c).
 */
static void pool_reuses_blocks_by_size_class(void **state)
{
    (void)state;
    sv_pool_release();
    unsigned char *p = sv_pool_malloc(100);
    assert_non_null(p);
    assert_int_equal((uintptr_t)p % 16, 0);
    memset(p, 0xab, 100);
    sv_pool_free(p);
    assert_int_equal(sv_pool_kept_bytes(), 128);
    /* the same class (65..128 bytes) gets the same block back, another class does not */
    unsigned char *q = sv_pool_malloc(128);
    assert_ptr_equal(q, p);
    assert_int_equal(sv_pool_kept_bytes(), 0);
    unsigned char *r = sv_pool_malloc(129);
    assert_non_null(r);
    assert_ptr_not_equal(r, q);
    memset(r, 0x5a, 129);
    assert_int_equal(q[0], 0xab); /* r does not overlap q */
    /* larger than the largest class: straight from malloc, never kept */
    unsigned char *big = sv_pool_malloc(100000);
    assert_non_null(big);
    assert_int_equal((uintptr_t)big % 16, 0);
    memset(big, 1, 100000);
    sv_pool_free(big);
    sv_pool_free(NULL);
    sv_pool_free(q);
    sv_pool_free(r);
    assert_int_equal(sv_pool_kept_bytes(), 128 + 256);
    sv_pool_release();
    assert_int_equal(sv_pool_kept_bytes(), 0);
}

static void pool_keeps_at_most_8_mib_per_class(void **state)
{
    (void)state;
    enum { N = 5000 }; /* 5000 blocks of 2 KiB: 10 MB */
    static void *blocks[N];
    sv_pool_release();
    for (int i = 0; i < N; i++) {
        blocks[i] = sv_pool_malloc(2048);
        assert_non_null(blocks[i]);
    }
    for (int i = 0; i < N; i++)
        sv_pool_free(blocks[i]);
    assert_int_equal(sv_pool_kept_bytes(), (size_t)8 << 20); /* 4096 blocks */
    sv_pool_release();
}

/* Every file of dir, then dir (the recording tests' data directories). */
static void remove_tree(const char *dir)
{
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
}

/* The descriptor this process has open on a path under `under`, or -1. */
static int fd_of_file_under(const char *under)
{
    DIR *d = opendir("/proc/self/fd");
    assert_non_null(d);
    struct dirent *e;
    int found = -1;
    while ((e = readdir(d))) {
        char link[300], target[1024];
        snprintf(link, sizeof link, "/proc/self/fd/%s", e->d_name);
        ssize_t n = readlink(link, target, sizeof target - 1);
        if (n <= 0)
            continue;
        target[n] = '\0';
        if (strncmp(target, under, strlen(under)) == 0 && strstr(target, ".crec"))
            found = atoi(e->d_name);
    }
    closedir(d);
    return found;
}

/* A disk that fills up mid-session: the recording's file is swapped for /dev/full, whose
 * every write fails with ENOSPC. The recording stops, every member hears it once, and the
 * session goes on stepping; the catalog row keeps what was written. */
static void a_full_disk_stops_the_recording_not_the_session(void **state)
{
    (void)state;
    char dir[] = "/tmp/crane-unit-record-XXXXXX";
    assert_non_null(mkdtemp(dir));
    fixture *fx = make_server_fixture((const char *[]){SCENARIO, NULL}, CODES, dir);
    char err[512];
    sv_session *s = fx->srv->sessions[0];
    assert_non_null(s->rec);
    join(fx, 0, "4444", "watcher");
    join(fx, 1, "2222", "ground");
    for (int i = 0; i < 120; i++) { /* 2 s: two flushes that work */
        fx->now += 1000 / 60;
        sv_server_tick(fx->srv, fx->now);
    }
    assert_int_equal(count_events(fx, 0, PEV_RECORDING_STOPPED, NULL), 0);
    int fd = fd_of_file_under(dir);
    assert_in_range(fd, 0, 100000);
    int full = open("/dev/full", O_WRONLY);
    assert_in_range(full, 0, 100000);
    assert_int_equal(dup2(full, fd), fd);
    close(full);
    uint32_t tick0 = sv_session_tick_now(s);
    /* A hand signal is an event to record: the next flush writes it and fails. */
    msg_signal sg = {.signal = SIG_STOP};
    uint8_t buf[16];
    int len = proto_encode_signal(buf, sizeof buf, &sg);
    sv_server_on_receive(fx->srv, 1, PROTO_CH_CONTROL, buf, (size_t)len, fx->now);
    for (int i = 0; i < 180; i++) {
        fx->now += 1000 / 60;
        sv_server_tick(fx->srv, fx->now);
    }
    msg_event ev;
    assert_int_equal(count_events(fx, 0, PEV_RECORDING_STOPPED, &ev), 1);
    assert_contains(ev.b, "No space left on device");
    assert_int_equal(count_events(fx, 1, PEV_RECORDING_STOPPED, NULL), 1);
    assert_in_range(sv_session_tick_now(s), tick0 + 300, tick0 + 400); /* still stepping */
    fake_clear(&fx->net);
    sv_server_destroy(fx->srv);
    free(fx);
    /* The row says what happened to the session, and the file replays what it holds. */
    sv_catalog *c = NULL;
    assert_int_equal(sv_catalog_open(&c, dir, err, sizeof err), 0);
    sv_rec_entry *rows = NULL;
    int n = 0;
    assert_int_equal(sv_catalog_list(c, &rows, &n), 0);
    assert_int_equal(n, 1);
    assert_int_equal(rows[0].result, SV_REC_NOT_COMPLETED);
    rec_reader *r = NULL;
    assert_int_equal(rec_reader_open(&r, rows[0].file, NULL, err, sizeof err), 0);
    assert_in_range(rec_reader_info(r)->last_step, 1, (uint64_t)tick0);
    rec_reader_close(r);
    free(rows);
    sv_catalog_close(c);
    remove_tree(dir);
}

/* ------------------------------------------------------------------------------------------
 * Issue 17 item 12: where a client finds the axis kinds (docs/protocol.md 4.2 and 5). For
 * every shipped scenario, an observer's WELCOME from the server is decoded and its scenario
 * JSON read as a client in another language would, with a JSON parser at the documented
 * place: /cranes/C/definition/axes/A/kind, the definition's axes array in order (not
 * /cranes/C/axes, the initial values by id). Each crane has as many of them as the
 * snapshot's n_axes, and an axis the document puts in 1e-4 rad ("revolute", "rotator") or
 * mm ("prismatic", "hoist") is quantised in that unit by the server: 1 (rad or m) is
 * 10000 or 1000 on the wire.
 */
static int observer_seat(const sv_session *s)
{
    for (int k = 0; k < s->n_seats; k++)
        if (s->seats[k].role == ROLE_OBSERVER)
            return k;
    fail_msg("%s has no observer seat", s->path);
    return -1;
}

/* Reads the kinds of the welcome's scenario (the document's place) and checks them against
 * the server's quantisation of the session's scenario; returns the axes seen. */
static int check_axis_kinds(const char *file, const msg_welcome *w, const sv_session *s)
{
    cJSON *doc = cJSON_ParseWithLength(w->scenario, w->scenario_len);
    if (!doc)
        fail_msg("%s: the welcome's scenario is not JSON", file);
    const cJSON *cranes = cJSON_GetObjectItemCaseSensitive(doc, "cranes");
    if (!cJSON_IsArray(cranes))
        fail_msg("%s: the welcome's scenario has no /cranes array", file);
    assert_int_equal(cJSON_GetArraySize(cranes), s->sc->n_cranes);
    static world_state ws;
    static proto_state st;
    memset(&ws, 0, sizeof ws);
    for (int c = 0; c < s->sc->n_cranes; c++)
        for (int a = 0; a < SIM_MAX_AXES; a++)
            ws.crane[c].q[a] = 1.0;
    proto_state_from_world(&st, s->sc, &ws, NULL);
    int seen = 0;
    for (int c = 0; c < cJSON_GetArraySize(cranes); c++) {
        const cJSON *def =
            cJSON_GetObjectItemCaseSensitive(cJSON_GetArrayItem(cranes, c), "definition");
        const cJSON *axes = cJSON_GetObjectItemCaseSensitive(def, "axes");
        if (!cJSON_IsObject(def) || !cJSON_IsArray(axes))
            fail_msg("%s: /cranes/%d/definition/axes is not an array in the welcome", file, c);
        assert_int_equal(cJSON_GetArraySize(axes), st.n_axes[c]);
        for (int a = 0; a < cJSON_GetArraySize(axes); a++) {
            const cJSON *kind =
                cJSON_GetObjectItemCaseSensitive(cJSON_GetArrayItem(axes, a), "kind");
            if (!cJSON_IsString(kind))
                fail_msg("%s: /cranes/%d/definition/axes/%d/kind is not a string", file, c, a);
            const char *k = kind->valuestring;
            int angle = strcmp(k, "revolute") == 0 || strcmp(k, "rotator") == 0;
            int length = strcmp(k, "prismatic") == 0 || strcmp(k, "hoist") == 0;
            if (!angle && !length)
                fail_msg("%s: /cranes/%d/definition/axes/%d/kind is '%s'", file, c, a, k);
            print_message("%s: /cranes/%d/definition/axes/%d/kind %s: 1 %s = %d\n", file, c, a,
                          k, angle ? "rad" : "m", (int)st.crane[c].q[a]);
            assert_int_equal(st.crane[c].q[a], angle ? 10000 : 1000);
            seen++;
        }
    }
    cJSON_Delete(doc);
    return seen;
}

static void every_scenario_s_welcome_has_its_axis_kinds_where_the_document_says(void **state)
{
    (void)state;
    DIR *d = opendir(CRANE_SOURCE_DIR "/scenarios");
    assert_non_null(d);
    int scenarios = 0, axes = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        size_t n = strlen(e->d_name);
        if (n < 6 || strcmp(e->d_name + n - 5, ".json") != 0)
            continue;
        char path[512];
        snprintf(path, sizeof path, CRANE_SOURCE_DIR "/scenarios/%s", e->d_name);
        fixture *fx = make_fixture(path, NULL);
        const sv_session *s = fx->srv->sessions[0];
        join(fx, 0, s->seats[observer_seat(s)].code, "reader");
        msg_welcome w = first_welcome(fx, 0);
        assert_int_equal(w.session_id, s->id);
        axes += check_axis_kinds(e->d_name, &w, s);
        scenarios++;
        teardown((void **)&fx);
    }
    closedir(d);
    assert_int_ge(scenarios, 10); /* the shipped scenarios were found */
    assert_int_ge(axes, scenarios);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(codes_spec_with_every_role_parses),
        cmocka_unit_test(a_full_disk_stops_the_recording_not_the_session),
        cmocka_unit_test(codes_spec_errors_name_the_item),
        cmocka_unit_test(random_codes_are_eight_letters_without_look_alikes),
        cmocka_unit_test(wrong_codes_back_off_then_ban),
        cmocka_unit_test(cookies_are_bound_to_address_port_key_and_time),
        cmocka_unit_test(the_server_budget_of_wrong_codes_spares_clean_addresses),
        cmocka_unit_test(a_guessing_address_waits_and_the_crew_does_not),
        cmocka_unit_test(pool_reuses_blocks_by_size_class),
        cmocka_unit_test(pool_keeps_at_most_8_mib_per_class),
        cmocka_unit_test(every_seat_gets_a_unique_code),
        cmocka_unit_test(operator_code_without_crane_is_refused_for_two_cranes),
        cmocka_unit_test(bad_scenario_names_the_file),
        cmocka_unit_test(every_scenario_s_welcome_has_its_axis_kinds_where_the_document_says),
        cmocka_unit_test(command_line_defaults_and_errors),
        cmocka_unit_test(command_line_takes_opt_equals_value),
        cmocka_unit_test(bucket_passes_the_burst_then_the_rate),
        cmocka_unit_test(flood_from_many_sources_leaves_a_steady_client_alone),
        cmocka_unit_test(zero_rate_passes_everything),
        cmocka_unit_test(newest_frame_sets_the_levers_and_old_ones_are_stale),
        cmocka_unit_test(sequence_numbers_wrap),
        cmocka_unit_test(invalid_levers_and_axis_counts_are_refused),
        cmocka_unit_test(deadman_trips_once_after_250_ms_and_clears_on_input),
        cmocka_unit_test(a_ticked_frame_waits_for_its_tick_however_early_it_came),
        cmocka_unit_test(ticked_levers_are_released_past_the_grace_and_return_with_a_frame),
        cmocka_unit_test(ticked_frames_out_of_order_too_far_ahead_or_beyond_the_queue_are_refused),
        cmocka_unit_test(operator_loss_halts_until_the_seat_is_retaken),
        cmocka_unit_test(faults_act_between_levers_and_world),
        cmocka_unit_test_setup_teardown(wrong_code_is_rejected_without_detail, setup, teardown),
        cmocka_unit_test_setup_teardown(old_protocol_version_is_rejected, setup, teardown),
        cmocka_unit_test_setup_teardown(garbage_before_hello_is_refused, setup, teardown),
        cmocka_unit_test_setup_teardown(a_short_first_message_gets_the_whole_reject_text, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(operator_gets_a_welcome_with_the_scenario, setup, teardown),
        cmocka_unit_test_setup_teardown(
            operator_lost_and_seat_retaken_after_disconnect, setup, teardown),
        cmocka_unit_test_setup_teardown(the_same_code_from_a_new_connection_takes_the_seat_over,
                                        setup, teardown),
        cmocka_unit_test_setup_teardown(a_message_on_the_wrong_channel_is_dropped_and_counted,
                                        setup, teardown),
        cmocka_unit_test_setup_teardown(display_names_are_relayed_as_utf8, setup, teardown),
        cmocka_unit_test_setup_teardown(while_paused_every_snapshot_is_full, setup, teardown),
        cmocka_unit_test_setup_teardown(forged_input_from_a_signal_person_moves_nothing, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(deadman_event_goes_to_everyone_once, setup, teardown),
        cmocka_unit_test_setup_teardown(signals_are_relayed_with_the_modifier, setup, teardown),
        cmocka_unit_test_setup_teardown(only_the_instructor_pauses_and_pause_stops_the_clock, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(events_reach_every_member_once_in_order, setup, teardown),
        cmocka_unit_test_setup_teardown(the_snapshot_wind_is_steady_plus_gust, setup, teardown),
        cmocka_unit_test_setup_teardown(snapshots_carry_the_anemometer_sampled_once_a_second, setup,
                                        teardown),
        cmocka_unit_test(a_slew_brake_that_fails_to_hold_creeps_the_way_it_last_turned),
        cmocka_unit_test(the_admin_opens_lists_and_ends_sessions_and_nobody_else_can),
        cmocka_unit_test_setup_teardown(snapshots_at_each_rate_and_deltas_after_an_ack, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(garbage_gets_a_peer_kicked, setup, teardown),
        cmocka_unit_test_setup_teardown(garbage_spread_over_time_is_only_counted, setup, teardown),
        cmocka_unit_test_setup_teardown(the_51st_bad_message_in_10_s_kicks_and_the_50th_does_not,
                                        setup, teardown),
        cmocka_unit_test_setup_teardown(silent_peer_is_dropped_after_the_hello_timeout, setup,
                                        teardown),
        cmocka_unit_test(instructor_lists_sessions_and_watches_another_one),
        cmocka_unit_test_setup_teardown(shutdown_tells_everyone, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
