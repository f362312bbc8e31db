/*
 * test_session_reject.c: who may join and who may move a crane, against the real
 * crane-server. A wrong code and a second operator on a taken seat are refused with their
 * reasons (crane-client exits 3); a hello of protocol version 0 is refused as a version
 * mismatch (client core, hand-made hello); a signal person's forged operator inputs move
 * nothing; a display name that is not UTF-8 is written as valid JSON. The waits only guard against
 * a hang.
 */
#include "client.h"
#include "harness.h"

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

#define SCENARIO CRANE_SOURCE_DIR "/tests/integration/data/quick-lift.json"
#define WAIT_S 30.0 /* generous: only guards against a hang */

typedef it_fixture fixture;

static int group_setup(void **state)
{
    *state = it_fixture_create(sizeof(fixture), "reject", SCENARIO);
    return *state ? 0 : -1;
}

/* One look, no wait: the client has exited, or the line holding the text was waited for. */
#define assert_file_has(path, needle) it_assert_file_wait_for(path, needle, 0)

static void a_wrong_code_is_rejected_and_the_client_exits_3(void **state)
{
    fixture *f = *state;
    pid_t p = it_client_start(&f->ps, f->srv.port, "not-a-code", "wrong", f->dir, NULL);
    assert_int_gt(p, 0);
    assert_int_equal(it_wait(&f->ps, p, WAIT_S), 3);
    char path[512];
    it_client_file(path, sizeof path, f->dir, "wrong", "err");
    assert_file_has(path, "rejected (bad_code)");
}

/* The operator code from a second client takes the seat over at once: the first is told
 * ("rejected (taken_over)"; exit 5, a connection that had joined and was closed) and the
 * second has joined as the operator. */
static void the_same_operator_code_takes_the_seat_over(void **state)
{
    fixture *f = *state;
    const char *op = it_server_code(&f->srv, "operator", "TC1");
    assert_non_null(op);
    /* --duration only caps a hang. */
    const char *const args[] = {"--duration", "300", NULL};
    pid_t first = it_client_start(&f->ps, f->srv.port, op, "first", f->dir, args);
    char path[512];
    it_client_file(path, sizeof path, f->dir, "first", "err");
    it_assert_file_wait_for(path, "joined session", WAIT_S);

    pid_t second = it_client_start(&f->ps, f->srv.port, op, "second", f->dir, args);
    assert_int_equal(it_wait(&f->ps, first, WAIT_S), 5);
    assert_file_has(path, "rejected (taken_over)");
    it_client_file(path, sizeof path, f->dir, "second", "err");
    it_assert_file_wait_for(path, "joined session", WAIT_S);
    assert_file_has(path, "as operator");
    it_term(second);
    assert_int_equal(it_wait(&f->ps, second, WAIT_S), 0);
}

/* ENet 1.3 has no IPv6: an IPv6 address to --connect is refused at once, saying why. */
static void an_ipv6_address_is_refused_with_the_reason(void **state)
{
    fixture *f = *state;
    char bin[512], err[600];
    it_bin(bin, sizeof bin, "crane-client");
    snprintf(err, sizeof err, "%s/v6.err", f->dir);
    const char *argv[] = {bin, "--headless", "--connect", "[::1]:7771", "--code", "X", NULL};
    pid_t p = it_spawn(&f->ps, argv, NULL, err);
    assert_int_gt(p, 0);
    assert_int_equal(it_wait(&f->ps, p, WAIT_S), 2);
    assert_file_has(err, "an IPv6 address; ENet 1.3 speaks IPv4 only");
}

/* Services clients until pred(cl) holds for the first one or the time is up. */
static int service_until(cl_client **cls, int n, double timeout_s, int (*pred)(cl_client *))
{
    double deadline = it_now() + timeout_s;
    while (it_now() < deadline) {
        for (int i = 0; i < n; i++)
            cl_client_service(cls[i], 1);
        if (pred(cls[0]))
            return 1;
    }
    return 0;
}

/* service_until() as an assert: when pred does not hold in time, prints each client's state
 * and fails naming the predicate. */
#define assert_serviced_until(cls, n, timeout_s, pred)                                             \
    service_until_or_fail(cls, n, timeout_s, pred, #pred)
static void service_until_or_fail(cl_client **cls, int n, double timeout_s,
                                  int (*pred)(cl_client *), const char *what)
{
    if (service_until(cls, n, timeout_s, pred))
        return;
    for (int i = 0; i < n; i++) {
        const char *why = cl_client_reason(cls[i]);
        print_error("client %d of %d: %s%s%s, %s\n", i + 1, n,
                    cl_state_name(cl_client_state(cls[i])), why && *why ? ": " : "", why ? why : "",
                    cl_client_latest(cls[i]) ? "has snapshots" : "no snapshot yet");
    }
    fail_msg("%s did not hold for the first client within %.0f s", what, timeout_s);
}

static int is_ended(cl_client *cl)
{
    cl_state s = cl_client_state(cl);
    return s != CL_STATE_CONNECTING && s != CL_STATE_JOINED;
}

static void an_old_protocol_version_is_rejected(void **state)
{
    fixture *f = *state;
    cl_client *cl = NULL;
    char err[256];
    cl_config cfg = {.host = "127.0.0.1", .port = f->srv.port, .manual_hello = 1};
    assert_int_equal(cl_client_create(&cfg, &cl, err, sizeof err), 0);
    msg_hello h = {.version = 0};
    snprintf(h.code, sizeof h.code, "%s", it_server_code(&f->srv, "observer", NULL));
    snprintf(h.name, sizeof h.name, "old");
    uint8_t buf[PROTO_MAX_CLIENT_MSG];
    int len = proto_encode_hello(buf, sizeof buf, &h);
    assert_int_gt(len, 0);
    /* Until ENet has connected, a send is refused with CL_ESTATE. */
    double deadline = it_now() + WAIT_S;
    int sent = CL_ESTATE;
    while (sent == CL_ESTATE && it_now() < deadline) {
        cl_client_service(cl, 5);
        sent = cl_client_send_raw(cl, PROTO_CH_CONTROL, buf, (size_t)len, 1);
    }
    assert_int_equal(sent, 0);
    assert_serviced_until(&cl, 1, WAIT_S, is_ended);
    assert_int_equal(cl_client_state(cl), CL_STATE_REJECTED);
    const msg_reject *rj = cl_client_reject(cl);
    assert_non_null(rj);
    assert_int_equal(rj->reason, REJECT_VERSION);
    fprintf(stderr, "version 0: rejected: %s\n", rj->text);
    cl_client_destroy(cl);
}

static int has_snapshot(cl_client *cl)
{
    return cl_client_latest(cl) != NULL;
}

static void a_signal_persons_forged_input_moves_nothing(void **state)
{
    fixture *f = *state;
    char err[256];
    cl_client *watch = NULL, *sig = NULL;
    cl_config wc = {.host = "127.0.0.1",
                    .port = f->srv.port,
                    .code = it_server_code(&f->srv, "observer", NULL),
                    .name = "watcher"};
    cl_config sc = {.host = "127.0.0.1",
                    .port = f->srv.port,
                    .code = it_server_code(&f->srv, "signal", NULL),
                    .name = "forger"};
    assert_int_equal(cl_client_create(&wc, &watch, err, sizeof err), 0);
    assert_int_equal(cl_client_create(&sc, &sig, err, sizeof err), 0);
    cl_client *both[2] = {watch, sig};
    assert_serviced_until(both, 2, WAIT_S, has_snapshot);
    cl_client *rev[2] = {sig, watch};
    assert_serviced_until(rev, 2, WAIT_S, has_snapshot);
    assert_int_equal(cl_client_welcome(sig)->role, ROLE_SIGNAL);
    /* Nobody holds the operator seat, and nobody has (the crane is not halted), so only
     * the forger could move the crane. */
    proto_crane before = cl_client_latest(watch)->crane[0];
    assert_int_equal(cl_client_set_input(sig, &(crane_input){.lever = {1, 1, 1}}), CL_EROLE);

    /* 90 forged inputs, one per 1/60 s as an operator's client sends them (counted, not
     * timed, so a loaded machine sends as many). */
    uint8_t buf[PROTO_MAX_CLIENT_MSG];
    uint32_t seq = 0;
    double next = 0;
    uint64_t forged = 0;
    while (seq < 90) {
        if (it_now() >= next) {
            msg_input m;
            memset(&m, 0, sizeof m);
            m.ack_tick = cl_client_latest(sig)->tick;
            m.n_axes = 3;
            m.n_frames = 1;
            m.frames[0].seq = ++seq;
            for (int k = 0; k < 3; k++)
                m.frames[0].lever[k] = 32767;
            int len = proto_encode_input(buf, sizeof buf, &m);
            assert_int_gt(len, 0);
            if (cl_client_send_raw(sig, PROTO_CH_STATE, buf, (size_t)len, 0) == 0)
                forged++;
            next = it_now() + 1.0 / 60.0;
        }
        cl_client_service(watch, 1);
        cl_client_service(sig, 1);
    }
    /* Let whatever the server did reach the watcher: wait for a state from at least 0.5 s
     * of server time after the forger's newest tick. */
    uint32_t settle_tick =
        cl_client_latest(sig)->tick + (uint32_t)lround(0.5 / cl_client_welcome(watch)->dt);
    double deadline = it_now() + WAIT_S;
    while (cl_client_latest(watch)->tick < settle_tick && it_now() < deadline) {
        cl_client_service(watch, 5);
        cl_client_service(sig, 0);
    }
    assert_in_range(cl_client_latest(watch)->tick, settle_tick, UINT32_MAX);
    assert_in_range(forged, 1, 90);
    const proto_crane *after = &cl_client_latest(watch)->crane[0];
    for (int k = 0; k < 3; k++) {
        assert_int_equal(after->q[k], before.q[k]);
        assert_int_equal(after->qd[k], 0);
    }
    assert_int_equal(cl_client_state(watch), CL_STATE_JOINED);
    fprintf(stderr,
            "forged %llu inputs as a signal person; the crane did not move; the forger "
            "is %s\n",
            (unsigned long long)forged, cl_state_name(cl_client_state(sig)));
    cl_client_destroy(sig);
    cl_client_destroy(watch);
}

/* Display names are whatever bytes a client sends, and the server relays them: a name that
 * is not UTF-8 still makes every client's --events valid UTF-8 (so valid JSON), each bad
 * part written as U+FFFD (common/events_json.c). */
static void a_name_that_is_not_utf8_is_written_as_valid_json(void **state)
{
    fixture *f = *state;
    const char *obs = it_server_code(&f->srv, "observer", NULL);
    assert_non_null(obs);
    /* A stray byte, a lead byte cut short by '(', and a sequence cut by the end. */
    static const char name[] = "bad\xff\xc3(n\xe2\x82";
    static const char shown[] = "bad\xef\xbf\xbd\xef\xbf\xbd(n\xef\xbf\xbd";
    const char *const args[] = {"--duration", "300", NULL};
    pid_t watch = it_client_join(&f->ps, f->srv.port, obs, "watch", f->dir, args, WAIT_S);
    assert_int_gt(watch, 0);
    char path[512];
    pid_t named = it_client_start(&f->ps, f->srv.port, obs, name, f->dir, args);
    it_client_file(path, sizeof path, f->dir, "watch", "jsonl");
    it_assert_file_wait_for(path, "(n", WAIT_S); /* its role_joined, however written */
    it_term(named);
    it_term(watch);
    assert_int_equal(it_wait(&f->ps, named, WAIT_S), 0);
    assert_int_equal(it_wait(&f->ps, watch, WAIT_S), 0);

    const char *const who[2] = {"watch", name}; /* the other's join, and its own */
    for (int i = 0; i < 2; i++) {
        it_client_file(path, sizeof path, f->dir, who[i], "jsonl");
        size_t len = 0;
        char *text = it_read_file(path, &len);
        assert_non_null(text);
        long bad = it_utf8_bad_offset(text, len);
        if (bad >= 0)
            fprintf(stderr, "%s: not UTF-8 at byte %ld:\n%s\n", path, bad, text);
        assert_int_equal(bad, -1);
        free(text);
        it_event ev[16];
        int n = it_read_events(path, ev, 16);
        assert_in_range(n, 1, 16);
        const char *a = NULL;
        for (int k = 0; k < n; k++)
            if (strcmp(ev[k].type, "role_joined") == 0 && strstr(ev[k].a, "(n"))
                a = ev[k].a;
        assert_non_null(a);
        assert_string_equal(a, shown);
    }
}

int main(void)
{
    /* The forged input first, while no operator has held the seat: once one has left, the
     * crane is halted (SIM_SW_HALT until an operator joins again) and no input could move
     * it, so that the forged one does not would prove nothing. */
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(a_signal_persons_forged_input_moves_nothing),
        cmocka_unit_test(a_wrong_code_is_rejected_and_the_client_exits_3),
        cmocka_unit_test(the_same_operator_code_takes_the_seat_over),
        cmocka_unit_test(an_ipv6_address_is_refused_with_the_reason),
        cmocka_unit_test(an_old_protocol_version_is_rejected),
        cmocka_unit_test(a_name_that_is_not_utf8_is_written_as_valid_json),
    };
    return cmocka_run_group_tests(tests, group_setup, it_fixture_teardown);
}
