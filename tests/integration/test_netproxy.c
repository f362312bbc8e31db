/*
 * test_netproxy.c: the impairment proxy does what the other integration tests rely on: it
 * loses, delays, duplicates and reorders about as configured, keeps clients apart, and
 * stops impairing at once when told to.
 */
#define _POSIX_C_SOURCE 200809L /* sockets */

#include "harness.h"
#include "netproxy.h"

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <arpa/inet.h>
#include <math.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#define N_SENT 1000

typedef struct {
    uint32_t seq;
    double sent;
} probe;

static int udp_socket(uint16_t *port)
{
    int fd = socket(AF_INET, SOCK_DGRAM, 0);
    struct sockaddr_in a = {.sin_family = AF_INET};
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t l = sizeof a;
    if (fd < 0 || bind(fd, (struct sockaddr *)&a, sizeof a) != 0 ||
        getsockname(fd, (struct sockaddr *)&a, &l) != 0)
        return -1;
    *port = ntohs(a.sin_port);
    return fd;
}

static void send_to(int fd, uint16_t port, const void *b, size_t n)
{
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons(port)};
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    sendto(fd, b, n, 0, (struct sockaddr *)&a, sizeof a);
}

typedef struct {
    int seen[N_SENT];
    int n, dups, reordered;
    uint32_t last;
    double sum, lo, hi;
} tally;

/* Takes every probe waiting on fd (waiting up to wait_ms for the first). */
static void drain(int fd, int wait_ms, tally *t)
{
    for (;;) {
        struct pollfd p = {.fd = fd, .events = POLLIN};
        if (poll(&p, 1, wait_ms) <= 0)
            return;
        wait_ms = 0;
        probe pr;
        if (recv(fd, &pr, sizeof pr, 0) != (ssize_t)sizeof pr)
            continue;
        double d = (it_now() - pr.sent) * 1000.0;
        if (pr.seq < N_SENT && t->seen[pr.seq]++)
            t->dups++;
        if (pr.seq < t->last)
            t->reordered++;
        t->last = pr.seq;
        t->sum += d;
        t->lo = t->n ? fmin(t->lo, d) : d;
        t->hi = fmax(t->hi, d);
        t->n++;
    }
}

/* Sends n probes through the proxy, one a millisecond, receiving as they come. */
static void run_probes(int cl, uint16_t proxy_port, int srv, int n, tally *t)
{
    memset(t, 0, sizeof *t);
    for (uint32_t i = 0; i < (uint32_t)n; i++) {
        probe pr = {i, it_now()};
        send_to(cl, proxy_port, &pr, sizeof pr);
        drain(srv, 1, t);
    }
    double end = it_now() + 0.4;
    while (it_now() < end)
        drain(srv, 20, t);
}

static void the_proxy_loses_delays_duplicates_and_reorders_as_configured(void **state)
{
    (void)state;
    uint16_t sport = 0, cport = 0;
    int srv = udp_socket(&sport), cl = udp_socket(&cport);
    assert_true(srv >= 0 && cl >= 0);
    np_impair bad = {
        .loss_pct = 20, .delay_ms = 100, .jitter_ms = 30, .dup_pct = 2, .reorder_pct = 5};
    np_config cfg = {.to_host = "127.0.0.1", .to_port = sport, .up = bad, .seed = 7};
    np_proxy *p = NULL;
    char err[256];
    assert_int_equal(np_proxy_start(&cfg, &p, err, sizeof err), 0);
    static tally t;
    run_probes(cl, np_proxy_port(p), srv, N_SENT, &t);
    int unique = 0;
    for (int i = 0; i < N_SENT; i++)
        unique += t.seen[i] > 0;
    double loss = 100.0 * (N_SENT - unique) / N_SENT, mean = t.sum / t.n;
    fprintf(stderr,
            "loss %.1f %%, %d duplicates, %d out of order, delay mean %.1f ms [%.1f, %.1f]\n", loss,
            t.dups, t.reordered, mean, t.lo, t.hi);
    assert_true(loss > 15 && loss < 25);
    assert_true(t.dups >= 5 && t.dups <= 40);
    assert_true(t.reordered > 0);
    assert_true(mean > 90 && mean < 115);
    assert_true(t.lo >= 69);
    assert_true(t.hi <= 190);

    /* Switched off: everything arrives, at once. */
    np_impair none = {0};
    np_proxy_set(p, &none, &none);
    run_probes(cl, np_proxy_port(p), srv, 200, &t);
    fprintf(stderr, "unimpaired: %d of 200, max delay %.2f ms\n", t.n, t.hi);
    assert_int_equal(t.n, 200);
    assert_int_equal(t.dups, 0);
    assert_true(t.hi < 20);
    np_proxy_stop(p);
    close(srv);
    close(cl);
}

static void replies_go_back_to_the_client_that_asked(void **state)
{
    (void)state;
    uint16_t sport = 0, p1 = 0, p2 = 0;
    int srv = udp_socket(&sport), c1 = udp_socket(&p1), c2 = udp_socket(&p2);
    np_config cfg = {.to_host = "127.0.0.1", .to_port = sport};
    np_proxy *p = NULL;
    char err[256];
    assert_int_equal(np_proxy_start(&cfg, &p, err, sizeof err), 0);
    send_to(c1, np_proxy_port(p), "one", 4);
    send_to(c2, np_proxy_port(p), "two", 4);
    /* The server echoes each datagram to where it came from: one proxy socket per client. */
    for (int i = 0; i < 2; i++) {
        struct pollfd pf = {.fd = srv, .events = POLLIN};
        assert_true(poll(&pf, 1, 1000) == 1);
        char b[8];
        struct sockaddr_in from;
        socklen_t fl = sizeof from;
        ssize_t r = recvfrom(srv, b, sizeof b, 0, (struct sockaddr *)&from, &fl);
        assert_int_equal(r, 4);
        sendto(srv, b, 4, 0, (struct sockaddr *)&from, fl);
    }
    const int fds[2] = {c1, c2};
    const char *want[2] = {"one", "two"};
    for (int i = 0; i < 2; i++) {
        struct pollfd pf = {.fd = fds[i], .events = POLLIN};
        assert_true(poll(&pf, 1, 1000) == 1);
        char b[8] = {0};
        assert_int_equal(recv(fds[i], b, sizeof b, 0), 4);
        assert_string_equal(b, want[i]);
    }
    np_stats st;
    np_proxy_get_stats(p, &st);
    assert_int_equal(st.clients, 2);
    np_proxy_stop(p);
    close(srv);
    close(c1);
    close(c2);
}

static void impairment_specs_parse(void **state)
{
    (void)state;
    np_impair im = {0};
    assert_int_equal(np_impair_parse("loss=20,delay=100,jitter=30,dup=2,reorder=5", &im), 0);
    assert_true(im.loss_pct == 20 && im.delay_ms == 100 && im.jitter_ms == 30 && im.dup_pct == 2 &&
                im.reorder_pct == 5);
    assert_int_equal(np_impair_parse("loss=0", &im), 0);
    assert_true(im.loss_pct == 0 && im.delay_ms == 100);
    assert_int_equal(np_impair_parse("loss=101", &im), -1);
    assert_int_equal(np_impair_parse("speed=3", &im), -1);
    assert_int_equal(np_impair_parse("delay=-1", &im), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(the_proxy_loses_delays_duplicates_and_reorders_as_configured),
        cmocka_unit_test(replies_go_back_to_the_client_that_asked),
        cmocka_unit_test(impairment_specs_parse),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
