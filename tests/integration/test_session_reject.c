/*
 * test_session_reject.c: who may join and who may move a crane, against the real
 * crane-server. A wrong code and a second operator on a taken seat are refused with their
 * reasons (crane-client exits 3); a hello of protocol version 0 is refused as a version
 * mismatch (client core, hand-made hello); a signal person's forged operator inputs move
 * nothing.
 */
#include "client.h"
#include "harness.h"

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SCENARIO CRANE_SOURCE_DIR "/tests/integration/data/quick-lift.json"

typedef struct {
    it_procs ps;
    it_server srv;
    char dir[256];
} fixture;

static int group_setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    if (!f || it_tmpdir(f->dir, sizeof f->dir, "reject") != 0)
        return -1;
    char err[512];
    snprintf(err, sizeof err, "%s/server.err", f->dir);
    const char *args[] = {"--scenario", SCENARIO, NULL};
    if (it_server_start(&f->ps, &f->srv, args, err, 15.0) != 0)
        return -1;
    *state = f;
    return 0;
}

static int group_teardown(void **state)
{
    fixture *f = *state;
    if (f) {
        it_procs_kill_all(&f->ps);
        free(f);
    }
    return 0;
}

static int file_has(const char *path, const char *needle)
{
    char *t = it_read_file(path, NULL);
    int r = t && strstr(t, needle);
    if (!r)
        fprintf(stderr, "%s does not contain '%s':\n%s\n", path, needle, t ? t : "(none)");
    free(t);
    return r;
}

static void a_wrong_code_is_rejected_and_the_client_exits_3(void **state)
{
    fixture *f = *state;
    pid_t p = it_client_start(&f->ps, f->srv.port, "not-a-code", "wrong", f->dir, NULL);
    assert_true(p > 0);
    assert_int_equal(it_wait(&f->ps, p, 15.0), 3);
    char path[512];
    it_client_file(path, sizeof path, f->dir, "wrong", "err");
    assert_true(file_has(path, "rejected (bad_code)"));
}

static void a_second_operator_on_a_taken_seat_is_rejected(void **state)
{
    fixture *f = *state;
    const char *op = it_server_code(&f->srv, "operator", "TC1");
    assert_non_null(op);
    const char *const args[] = {"--duration", "20", NULL};
    pid_t first = it_client_start(&f->ps, f->srv.port, op, "first", f->dir, args);
    char path[512];
    it_client_file(path, sizeof path, f->dir, "first", "err");
    assert_true(it_file_wait_for(path, "joined session", 10.0));

    pid_t second = it_client_start(&f->ps, f->srv.port, op, "second", f->dir, NULL);
    assert_int_equal(it_wait(&f->ps, second, 15.0), 3);
    it_client_file(path, sizeof path, f->dir, "second", "err");
    assert_true(file_has(path, "rejected (seat_taken)"));

    /* The first operator was not disturbed: it stops cleanly on request. */
    assert_true(it_alive(first));
    it_term(first);
    assert_int_equal(it_wait(&f->ps, first, 10.0), 0);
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
    assert_true(len > 0);
    /* Until ENet has connected, a send is refused with CL_ESTATE. */
    double deadline = it_now() + 5.0;
    int sent = CL_ESTATE;
    while (sent == CL_ESTATE && it_now() < deadline) {
        cl_client_service(cl, 5);
        sent = cl_client_send_raw(cl, PROTO_CH_CONTROL, buf, (size_t)len, 1);
    }
    assert_int_equal(sent, 0);
    assert_true(service_until(&cl, 1, 5.0, is_ended));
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
    assert_true(service_until(both, 2, 10.0, has_snapshot));
    cl_client *rev[2] = {sig, watch};
    assert_true(service_until(rev, 2, 10.0, has_snapshot));
    assert_int_equal(cl_client_welcome(sig)->role, ROLE_SIGNAL);
    /* Nobody holds the operator seat now, so only the forger could move the crane. */
    proto_crane before = cl_client_latest(watch)->crane[0];
    assert_int_equal(cl_client_set_input(sig, &(crane_input){.lever = {1, 1, 1}}), CL_EROLE);

    uint8_t buf[PROTO_MAX_CLIENT_MSG];
    uint32_t seq = 0;
    double end = it_now() + 1.5, next = 0;
    uint64_t forged = 0;
    while (it_now() < end) {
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
            assert_true(len > 0);
            if (cl_client_send_raw(sig, PROTO_CH_STATE, buf, (size_t)len, 0) == 0)
                forged++;
            next = it_now() + 1.0 / 60.0;
        }
        cl_client_service(watch, 1);
        cl_client_service(sig, 1);
    }
    /* Let whatever the server did reach the watcher. */
    double settle = it_now() + 0.5;
    while (it_now() < settle) {
        cl_client_service(watch, 5);
        cl_client_service(sig, 0);
    }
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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(a_wrong_code_is_rejected_and_the_client_exits_3),
        cmocka_unit_test(a_second_operator_on_a_taken_seat_is_rejected),
        cmocka_unit_test(an_old_protocol_version_is_rejected),
        cmocka_unit_test(a_signal_persons_forged_input_moves_nothing),
    };
    return cmocka_run_group_tests(tests, group_setup, group_teardown);
}
