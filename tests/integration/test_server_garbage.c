/*
 * test_server_garbage.c: hostile traffic at the real crane-server's port. Random datagrams
 * from many source ports (not ENet at all), then, inside a valid ENet connection that has
 * joined, every client message truncated at every length, messages of server-only types,
 * oversized ones and random bytes behind a valid magic. The server neither crashes nor
 * stops serving: a viewer that watched throughout got every snapshot the server sent it, at
 * least the idle keep-alive rate of the server's own time, a new client still joins, the
 * bad messages were counted, and the server stops cleanly. No wall-clock time is bounded:
 * the waits only guard against a hang.
 */
#define _POSIX_C_SOURCE 200809L /* sockets */

#include "client.h"
#include "harness.h"

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#define SCENARIO CRANE_SOURCE_DIR "/tests/integration/data/quick-lift.json"
#define WAIT_S 30.0 /* generous: only guards against a hang */

typedef it_fixture fixture;

static int setup(void **state)
{
    *state = it_fixture_create(sizeof(fixture), "garbage", SCENARIO);
    return *state ? 0 : -1;
}

static uint64_t rnd(uint64_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return *s;
}

/* n datagrams of 6000 bytes, longer than ENet's receive buffer (4096); returns how many
 * were sent. */
static int send_oversized(uint16_t port, int n)
{
    struct sockaddr_in to = {.sin_family = AF_INET, .sin_port = htons(port)};
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    static uint8_t buf[6000];
    memset(buf, 0x5a, sizeof buf);
    int fd = socket(AF_INET, SOCK_DGRAM, 0);
    assert_int_ge(fd, 0);
    int sent = 0;
    for (int i = 0; i < n; i++)
        sent += sendto(fd, buf, sizeof buf, 0, (struct sockaddr *)&to, sizeof to) ==
                (ssize_t)sizeof buf;
    close(fd);
    return sent;
}

/* Random datagrams from n_sockets source ports; returns how many were sent. */
static int spray_udp(uint16_t port, int n_sockets, int per_socket, uint64_t *seed)
{
    struct sockaddr_in to = {.sin_family = AF_INET, .sin_port = htons(port)};
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    uint8_t buf[1500];
    int sent = 0;
    for (int s = 0; s < n_sockets; s++) {
        int fd = socket(AF_INET, SOCK_DGRAM, 0);
        assert_int_ge(fd, 0);
        for (int i = 0; i < per_socket; i++) {
            size_t len = 1 + rnd(seed) % sizeof buf;
            for (size_t k = 0; k < len; k++)
                buf[k] = (uint8_t)rnd(seed);
            if (i % 4 == 0 && len > 4) {
                /* Looks like an ENet header (peer id 0x0fff = connect, a command byte). */
                buf[0] = 0x8f;
                buf[1] = 0xff;
            }
            if (sendto(fd, buf, len, 0, (struct sockaddr *)&to, sizeof to) >= 0)
                sent++;
        }
        close(fd);
    }
    return sent;
}

static void service_for(cl_client *const *cls, int n, double s)
{
    double end = it_now() + s;
    while (it_now() < end)
        for (int i = 0; i < n; i++)
            if (cls[i])
                cl_client_service(cls[i], 1);
}

static int joined_with_snapshot(cl_client *cl)
{
    return cl_client_state(cl) == CL_STATE_JOINED && cl_client_latest(cl) != NULL;
}

/* Services cl until it has joined and has a snapshot; fails with its state (and the
 * server's reason, if it was refused) when timeout_s passes first. */
static void wait_joined(cl_client *cl, const char *name, double timeout_s)
{
    double end = it_now() + timeout_s;
    while (it_now() < end && !joined_with_snapshot(cl))
        cl_client_service(cl, 5);
    if (!joined_with_snapshot(cl)) {
        const char *why = cl_client_reason(cl);
        fail_msg("%s has no snapshot after %.0f s: %s%s%s", name, timeout_s,
                 cl_state_name(cl_client_state(cl)), why && *why ? ": " : "", why ? why : "");
    }
}

/* Sends every prefix of msg (length 0 .. len - 1) on both channels. */
static int send_prefixes(cl_client *cl, const uint8_t *msg, int len)
{
    int n = 0;
    for (int l = 0; l < len; l++)
        for (int ch = 0; ch < PROTO_CH_COUNT; ch++)
            if (cl_client_send_raw(cl, ch, msg, (size_t)l, ch == PROTO_CH_CONTROL) == 0)
                n++;
    return n;
}

static void garbage_at_the_server_port_leaves_real_clients_unaffected(void **state)
{
    fixture *f = *state;
    const char *obs = it_server_code(&f->srv, "observer", NULL);
    const char *sig = it_server_code(&f->srv, "signal", NULL);
    /* The watcher is stopped by the test once the garbage is over, so that it has watched
     * throughout however long that took; --duration only caps a run that hangs. */
    const char *const watch_args[] = {"--duration", "300", NULL};
    pid_t watch = it_client_start(&f->ps, f->srv.port, obs, "watch", f->dir, watch_args);
    char path[512];
    it_client_file(path, sizeof path, f->dir, "watch", "err");
    it_assert_file_wait_for(path, "joined session", WAIT_S);

    uint64_t seed = 0x9e3779b97f4a7c15ull;
    int sprayed = spray_udp(f->srv.port, 16, 200, &seed);

    char err[256];
    cl_client *bad = NULL;
    cl_config bc = {.host = "127.0.0.1", .port = f->srv.port, .code = sig, .name = "garbler"};
    assert_int_equal(cl_client_create(&bc, &bad, err, sizeof err), 0);
    wait_joined(bad, "the garbler", WAIT_S);

    uint8_t m[PROTO_MAX_CLIENT_MSG * 2];
    int sent = 0, len;
    msg_hello h = {.version = PROTO_VERSION};
    snprintf(h.code, sizeof h.code, "%s", sig);
    snprintf(h.name, sizeof h.name, "again");
    len = proto_encode_hello(m, sizeof m, &h);
    sent += send_prefixes(bad, m, len);
    msg_input in = {.n_axes = 3, .n_frames = 4};
    for (int k = 0; k < 4; k++)
        in.frames[k].seq = (uint32_t)(100 - k);
    len = proto_encode_input(m, sizeof m, &in);
    sent += send_prefixes(bad, m, len);
    len = proto_encode_ack(m, sizeof m, &(msg_ack){.ack_tick = 5});
    sent += send_prefixes(bad, m, len);
    len = proto_encode_signal(m, sizeof m, &(msg_signal){.signal = SIG_HOIST});
    sent += send_prefixes(bad, m, len);
    len = proto_encode_instructor(m, sizeof m, &(msg_instructor){.cmd = ICMD_PAUSE});
    sent += send_prefixes(bad, m, len);
    service_for(&bad, 1, 0.2);
    /* Server-only message types, an unknown type, random bodies behind the magic, and
     * messages larger than any client message may be. */
    for (int type = 0; type < 40 && cl_client_state(bad) == CL_STATE_JOINED; type++) {
        for (int rep = 0; rep < 4; rep++) {
            size_t l = 2 + rnd(&seed) % 64;
            m[0] = PROTO_MAGIC;
            m[1] = type < 20 ? (uint8_t)type : (uint8_t)rnd(&seed);
            for (size_t k = 2; k < l; k++)
                m[k] = (uint8_t)rnd(&seed);
            if (cl_client_send_raw(bad, rep % 2, m, l, rep % 2 == 0) == 0)
                sent++;
        }
        service_for(&bad, 1, 0.01);
    }
    memset(m, 0xab, sizeof m);
    m[0] = PROTO_MAGIC;
    m[1] = MSG_INPUT;
    if (cl_client_send_raw(bad, PROTO_CH_STATE, m, sizeof m, 0) == 0)
        sent++;
    service_for(&bad, 1, 0.5);
    cl_state bad_state = cl_client_state(bad);
    cl_client_destroy(bad);
    sprayed += spray_udp(f->srv.port, 4, 200, &seed);

    /* The server still answers: a new client joins and gets snapshots. */
    cl_client *fresh = NULL;
    cl_config fc = {.host = "127.0.0.1", .port = f->srv.port, .code = obs, .name = "fresh"};
    assert_int_equal(cl_client_create(&fc, &fresh, err, sizeof err), 0);
    wait_joined(fresh, "the fresh observer", WAIT_S);
    cl_client_destroy(fresh);
    /* Datagrams too long for ENet (the spray above overflows the socket's buffer, so these
     * come once it has drained). */
    int oversized = send_oversized(f->srv.port, 3);
    assert_int_equal(oversized, 3);
    sprayed += oversized;

    /* The viewer that watched throughout, and 2 s more, was never starved: it got every
     * snapshot the server sent it (none missing from their sequence numbers), and at least
     * the idle keep-alive (every SV_IDLE_SNAPSHOT_MS = 250 ms, 4 Hz; more while the world
     * still moves) over the span of server time it rendered. */
    it_sleep(2.0);
    it_term(watch);
    assert_int_equal(it_wait(&f->ps, watch, WAIT_S), 0);
    double snaps = it_file_stat(path, "snapshots"), lost = it_file_stat(path, "lost");
    char csv_path[512];
    it_client_file(csv_path, sizeof csv_path, f->dir, "watch", "csv");
    it_csv c;
    assert_int_equal(it_csv_read(csv_path, &c), 0);
    assert_cmp(c.n_rows, >, 1);
    int tc = it_csv_col(&c, "t");
    assert_cmp(tc, >=, 0);
    double span = it_csv_at(&c, c.n_rows - 1, tc) - it_csv_at(&c, 0, tc);
    it_csv_free(&c);
    fprintf(stderr,
            "sprayed %d random datagrams, sent %d malformed messages (the garbler ended %s); "
            "the watcher got %.0f snapshots (%.0f lost) over %.1f s of server time\n",
            sprayed, sent, cl_state_name(bad_state), snaps, lost, span);
    assert_cmp(lost, ==, 0);
    assert_cmp(span, >, 1.0);
    assert_cmp(snaps, >=, 0.8 * 4 * span);

    it_assert_alive(f->srv.pid, "crane-server", f->srv.err_path);
    assert_int_equal(it_server_stop(&f->ps, &f->srv, 10.0), 0);
    /* ... and it counted what it dropped. */
    char *log = it_read_file(f->srv.err_path, NULL);
    assert_non_null(log);
    const char *line = strstr(log, "'garbler'");
    while (line && !strstr(line, "disconnected:"))
        line = strstr(line + 1, "'garbler'");
    assert_non_null(line);
    const char *p = strstr(line, "messages, ");
    assert_non_null(p);
    long n_bad = strtol(p + strlen("messages, "), NULL, 10);
    fprintf(stderr, "server counted %ld bad messages from the garbler\n", n_bad);
    assert_cmp(n_bad, >, 0);
    /* The datagrams went through the batched path (server/sv_udp.c), many per system call,
     * and the oversized ones were dropped there. */
    unsigned long long sends, send_calls, refused, recvs, recv_calls, too_long;
    p = strstr(log, "UDP: ");
    assert_non_null(p);
    assert_int_equal(sscanf(p,
                            "UDP: %llu datagrams sent in %llu sendmmsg calls (%llu refused), "
                            "%llu received in %llu recvmmsg calls (%llu too long)",
                            &sends, &send_calls, &refused, &recvs, &recv_calls, &too_long),
                     6);
    fprintf(stderr,
            "server UDP: %llu sent in %llu calls, %llu received in %llu calls, %llu too "
            "long\n",
            sends, send_calls, recvs, recv_calls, too_long);
    assert_cmp(sends, >=, snaps); /* the watcher's snapshots among them */
    assert_cmp(send_calls, <, sends);
    assert_cmp(recvs, >, 100);
    assert_cmp(recv_calls, <, recvs);
    assert_cmp(too_long, >=, 3);
    assert_int_equal(refused, 0);
    free(log);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(garbage_at_the_server_port_leaves_real_clients_unaffected,
                                        setup, it_fixture_teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
