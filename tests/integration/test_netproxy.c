/*
 * test_netproxy.c: the impairment proxy does what the other integration tests rely on: it
 * loses, delays, duplicates and reorders about as configured, releases what it queued in
 * the order of the delays it chose, keeps clients apart, and stops impairing at once when
 * told to.
 *
 * The checks are on what the proxy decided (its counters and its per-datagram log), with
 * tolerances that follow from the number of draws, and on what arrived (counts and order),
 * never on how long anything took: on a loaded machine a datagram may arrive any time after
 * its release, and the waits here only guard against a hang. With one client and a fixed
 * seed the draws depend only on the order the probes arrive in, so the run repeats exactly;
 * the tolerances say how far a correct proxy may stray for any seed.
 */
#define _POSIX_C_SOURCE 200809L /* sockets */

#include "harness.h"
#include "netproxy.h"

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include <arpa/inet.h>
#include <math.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#define N_IMPAIRED 2000
#define N_CLEAN 200
#define N_PROBES (N_IMPAIRED + N_CLEAN)
/* Copies in flight at most (sent by the test and neither dropped nor received yet), so that
 * no socket buffer on the way can overflow, however late a thread runs. */
#define WINDOW 128
#define HANG_S 120.0 /* only guards against a hang */

/* asserts.h's with a description of the figure: these print it, both sides and the
 * tolerance. */
#define assert_near_named(what, x, want, tol)                                                      \
    do {                                                                                           \
        double x_ = (x), w_ = (want), t_ = (tol);                                                  \
        if (!(fabs(x_ - w_) <= t_)) {                                                              \
            print_error("%s = %.4f, expected %.4f +- %.4f\n", what, x_, w_, t_);                   \
            fail();                                                                                \
        }                                                                                          \
    } while (0)
#define assert_between(what, x, lo, hi)                                                            \
    do {                                                                                           \
        double x_ = (x), l_ = (lo), h_ = (hi);                                                     \
        if (!(x_ >= l_ && x_ <= h_)) {                                                             \
            print_error("%s = %.4f, expected in [%.4f, %.4f]\n", what, x_, l_, h_);                \
            fail();                                                                                \
        }                                                                                          \
    } while (0)
/* k successes of n draws of probability p: within 4 binomial standard deviations
 * sqrt(n p (1 - p)) of n p (a correct proxy fails this for about one seed in 16,000). */
#define assert_binomial(what, k, n, p)                                                             \
    do {                                                                                           \
        double n_ = (double)(n), p_ = (p);                                                         \
        assert_near_named(what, (double)(k), n_ *p_, 4.0 * sqrt(n_ * p_ * (1.0 - p_)));            \
    } while (0)

typedef struct {
    uint32_t seq;
    double sent; /* it_now() at the test's sendto() */
} probe;

typedef struct {
    uint32_t seq;
    double sent, arrived; /* s, it_now() */
} arrival;

/* What reached the "server" socket, in the order it arrived. */
typedef struct {
    arrival a[2 * N_PROBES];
    int n;
} arrivals;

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

/* Takes every probe waiting on fd (waiting up to wait_ms for the first). */
static void drain(int fd, int wait_ms, arrivals *t)
{
    for (;;) {
        struct pollfd p = {.fd = fd, .events = POLLIN};
        if (poll(&p, 1, wait_ms) <= 0)
            return;
        wait_ms = 0;
        probe pr;
        if (recv(fd, &pr, sizeof pr, 0) != (ssize_t)sizeof pr || t->n == 2 * N_PROBES)
            continue;
        t->a[t->n++] = (arrival){pr.seq, pr.sent, it_now()};
    }
}

/* Copies still to come: probes the proxy has not read yet, plus copies it queued that have
 * not both arrived and been counted as sent (a copy can arrive before the proxy thread has
 * noted that it sent it). */
static long pending(np_proxy *p, uint32_t sent, const arrivals *t)
{
    np_stats st;
    np_proxy_get_stats(p, &st);
    long done = (long)st.up.out < t->n ? (long)st.up.out : t->n;
    return (long)sent - (long)st.up.in + (long)st.up.scheduled - done;
}

/* Receives until fewer than `below` copies are pending; fails after HANG_S. */
static void wait_pending(np_proxy *p, uint32_t sent, int srv, arrivals *t, long below)
{
    double deadline = it_now() + HANG_S;
    while (pending(p, sent, t) >= below) {
        if (it_now() > deadline) {
            np_stats st;
            np_proxy_get_stats(p, &st);
            fail_msg("no progress in %.0f s: %u probes sent, the proxy read %llu and queued "
                     "%llu copies, %d arrived",
                     HANG_S, (unsigned)sent, (unsigned long long)st.up.in,
                     (unsigned long long)st.up.scheduled, t->n);
        }
        drain(srv, 5, t);
    }
}

/* Sends probes first .. first + n - 1 through the proxy, at most WINDOW copies in flight,
 * and receives until every copy the proxy queued has arrived. */
static void run_probes(int cl, np_proxy *p, int srv, uint32_t first, uint32_t n, arrivals *t)
{
    for (uint32_t i = first; i < first + n; i++) {
        wait_pending(p, i, srv, t, WINDOW);
        probe pr = {i, it_now()};
        send_to(cl, np_proxy_port(p), &pr, sizeof pr);
        drain(srv, 0, t);
    }
    wait_pending(p, first + n, srv, t, 1);
}

/* One queued copy, as the proxy's log has it. */
typedef struct {
    uint32_t seq;
    int copy;
    uint64_t order; /* queued as the order-th copy */
    double due, delay;
    const np_decision *d;
} copy_rec;

static int by_release(const void *a, const void *b)
{
    const copy_rec *x = a, *y = b;
    if (x->due != y->due)
        return x->due < y->due ? -1 : 1;
    return x->order < y->order ? -1 : x->order > y->order;
}

/* The copies of log[0 .. n - 1] (probe seqs base ..), in the order the proxy must release
 * them: by due time, ties in the order queued. Returns how many. */
static int release_order(const np_decision *log, int n, uint32_t base, copy_rec *out)
{
    int k = 0;
    for (int i = 0; i < n; i++)
        for (int c = 0; c < log[i].copies; c++) {
            out[k] = (copy_rec){base + (uint32_t)i, c,
                                (uint64_t)k,        log[i].at_ms + log[i].delay_ms[c],
                                log[i].delay_ms[c], &log[i]};
            k++;
        }
    qsort(out, (size_t)k, sizeof *out, by_release);
    return k;
}

/* Checks that the proxy sent the copies in release order (their sent_rank from first_rank
 * on), none before it was due, and that exactly those arrived (in any order: loopback may,
 * in principle, swap two). Returns the number of copies released after a later probe's. */
static int check_release(const copy_rec *rel, int n_copies, uint64_t first_rank, const arrival *arr,
                         int n_arr)
{
    static int want[N_PROBES], got[N_PROBES];
    static double shortest[N_PROBES];
    memset(want, 0, sizeof want);
    memset(got, 0, sizeof got);
    int later = 0;
    for (int k = 0; k < n_copies; k++) {
        const np_decision *d = rel[k].d;
        if (d->sent_rank[rel[k].copy] != first_rank + (uint64_t)k) {
            print_error("probe %u copy %d (due at %.4f ms) went out as number %llu, its due "
                        "time puts it at %llu\n",
                        rel[k].seq, rel[k].copy, rel[k].due,
                        (unsigned long long)d->sent_rank[rel[k].copy],
                        (unsigned long long)(first_rank + (uint64_t)k));
            fail();
        }
        if (!(d->sent_ms[rel[k].copy] >= rel[k].due)) {
            print_error("probe %u copy %d sent at %.4f ms, due at %.4f ms\n", rel[k].seq,
                        rel[k].copy, d->sent_ms[rel[k].copy], rel[k].due);
            fail();
        }
        later += k > 0 && rel[k].seq < rel[k - 1].seq;
        assert_in_range(rel[k].seq, 0, N_PROBES - 1);
        if (!want[rel[k].seq]++ || rel[k].delay < shortest[rel[k].seq])
            shortest[rel[k].seq] = rel[k].delay;
    }
    assert_int_equal(n_arr, n_copies);
    for (int k = 0; k < n_arr; k++) {
        assert_in_range(arr[k].seq, 0, N_PROBES - 1);
        got[arr[k].seq]++;
        /* The one measured time checked, and from below only: no copy can arrive sooner
         * than the shortest delay scheduled for its probe, however busy the machine. */
        double measured = (arr[k].arrived - arr[k].sent) * 1000.0;
        if (want[arr[k].seq] && !(measured >= shortest[arr[k].seq] - 0.01)) {
            print_error("probe %u arrived %.3f ms after it was sent, its delay was %.3f ms\n",
                        arr[k].seq, measured, shortest[arr[k].seq]);
            fail();
        }
    }
    for (int s = 0; s < N_PROBES; s++)
        if (got[s] != want[s]) {
            print_error("probe %d: %d copies arrived, %d were queued\n", s, got[s], want[s]);
            fail();
        }
    return later;
}

static void the_proxy_loses_delays_duplicates_and_reorders_as_configured(void **state)
{
    (void)state;
    uint16_t sport = 0, cport = 0;
    int srv = udp_socket(&sport), cl = udp_socket(&cport);
    assert_int_ge(srv, 0);
    assert_int_ge(cl, 0);
    const double loss = 20, delay = 100, jitter = 30, dup = 2, reorder = 5;
    np_impair bad = {.loss_pct = loss,
                     .delay_ms = delay,
                     .jitter_ms = jitter,
                     .dup_pct = dup,
                     .reorder_pct = reorder};
    np_config cfg = {
        .to_host = "127.0.0.1", .to_port = sport, .up = bad, .seed = 7, .log_cap = N_PROBES};
    np_proxy *p = NULL;
    char err[256];
    assert_int_equal(np_proxy_start(&cfg, &p, err, sizeof err), 0);
    static arrivals t;
    static np_decision log[N_PROBES];
    static copy_rec rel[2 * N_PROBES];
    t.n = 0;
    run_probes(cl, p, srv, 0, N_IMPAIRED, &t);
    np_stats st;
    np_proxy_get_stats(p, &st);
    assert_int_equal(np_proxy_get_log(p, NP_UP, 0, log, N_PROBES), N_IMPAIRED);

    /* The log and the counters tell the same story. */
    uint64_t dropped = 0, survived = 0, duplicated = 0, copies = 0, held = 0;
    int n_plain = 0, n_held = 0;
    double plain_sum = 0, plain_lo = INFINITY, plain_hi = -INFINITY;
    double held_sum = 0, held_lo = INFINITY, held_hi = -INFINITY, all_sum = 0;
    for (int i = 0; i < N_IMPAIRED; i++) {
        const np_decision *d = &log[i];
        assert_int_equal(d->len, sizeof(probe));
        if (d->dropped)
            assert_int_equal(d->copies, 0);
        else
            assert_in_range(d->copies, 1, 2);
        if (d->copies < 2)
            assert_int_equal(d->reordered[1], 0);
        dropped += d->dropped;
        survived += !d->dropped;
        duplicated += d->copies == 2;
        for (int c = 0; c < d->copies; c++) {
            double ms = d->delay_ms[c];
            copies++;
            all_sum += ms;
            if (d->reordered[c]) {
                held++;
                n_held++;
                held_sum += ms;
                held_lo = fmin(held_lo, ms);
                held_hi = fmax(held_hi, ms);
            } else {
                n_plain++;
                plain_sum += ms;
                plain_lo = fmin(plain_lo, ms);
                plain_hi = fmax(plain_hi, ms);
            }
        }
    }
    assert_int_equal(st.up.in, N_IMPAIRED);
    assert_int_equal(st.up.dropped, dropped);
    assert_int_equal(st.up.duplicated, duplicated);
    assert_int_equal(st.up.reordered, held);
    assert_int_equal(st.up.scheduled, copies);
    assert_int_equal(st.up.out, copies);
    assert_int_equal(st.up.overflow, 0);
    assert_near_named("delay sum (stats against log)", st.up.delay_sum_ms, all_sum, 1e-6);
    assert_near_named("delay min (stats against log)", st.up.delay_min_ms, fmin(plain_lo, held_lo),
                      0);
    assert_near_named("delay max (stats against log)", st.up.delay_max_ms, fmax(plain_hi, held_hi),
                      0);

    double plain_mean = plain_sum / n_plain, held_mean = held_sum / n_held;
    fprintf(stderr,
            "decided: %llu of %d lost, %llu duplicated, %llu of %llu copies held back; delays "
            "%.2f ms [%.2f, %.2f] (%d copies), held back %.2f ms [%.2f, %.2f] (%d)\n",
            (unsigned long long)dropped, N_IMPAIRED, (unsigned long long)duplicated,
            (unsigned long long)held, (unsigned long long)copies, plain_mean, plain_lo, plain_hi,
            n_plain, held_mean, held_lo, held_hi, n_held);
    /* Loss of 20 % over N = 2000: sd = sqrt(2000 * 0.2 * 0.8) = 17.9, so +-72 (+-3.6 %).
     * Duplicates, 2 % of the ~1600 survivors: sd 5.6, +-22. Holds, 5 % of the ~1630
     * copies: sd 8.8, +-35. */
    assert_binomial("datagrams lost", dropped, N_IMPAIRED, loss / 100);
    assert_binomial("datagrams duplicated", duplicated, survived, dup / 100);
    assert_binomial("copies held back", held, copies, reorder / 100);
    /* Delays without the hold, uniform in [70, 130] ms: within the range exactly (decided,
     * not measured); the mean within 4 sd of the mean of n, sd = 60 / sqrt(12) / sqrt(n)
     * (0.45 ms for n ~ 1550, so +-1.8 ms); and the range used to its ends: no delay within
     * 1 ms of an end would happen (59/60)^n < 1e-9 of the time. */
    double sd_plain = 2 * jitter / sqrt(12.0);
    assert_between("lowest delay", plain_lo, delay - jitter, delay - jitter + 1);
    assert_between("highest delay", plain_hi, delay + jitter - 1, delay + jitter);
    assert_near_named("mean delay", plain_mean, delay, 4 * sd_plain / sqrt(n_plain));
    /* Held back: the delay plus uniform 10..50 ms, so in [80, 180], mean 130, sd =
     * sqrt(60^2 / 12 + 40^2 / 12) = 20.8 (+-9.3 ms for n ~ 80). */
    double sd_held = sqrt(sd_plain * sd_plain + 40.0 * 40.0 / 12.0);
    assert_between("lowest held-back delay", held_lo, delay - jitter + 10, delay + jitter + 50);
    assert_between("highest held-back delay", held_hi, delay - jitter + 10, delay + jitter + 50);
    assert_near_named("mean held-back delay", held_mean, delay + 30, 4 * sd_held / sqrt(n_held));

    /* Released in the order of the delays chosen (so later probes overtook), and every
     * copy arrived. */
    int n_rel = release_order(log, N_IMPAIRED, 0, rel);
    int later = check_release(rel, n_rel, 0, t.a, t.n);
    double lag_sum = 0, lag_max = 0;
    int seen_later = 0;
    for (int k = 0; k < t.n; k++) {
        double ms = (t.a[k].arrived - t.a[k].sent) * 1000.0;
        lag_sum += ms;
        lag_max = fmax(lag_max, ms);
        seen_later += k > 0 && t.a[k].seq < t.a[k - 1].seq;
    }
    fprintf(stderr,
            "released: %d copies, %d after a later probe's; arrived: %d, %d after a later "
            "probe; measured (not checked) %.1f ms mean, %.1f ms max\n",
            n_rel, later, t.n, seen_later, lag_sum / t.n, lag_max);
    assert_in_range(later, 1, n_rel);

    /* Switched off: nothing lost, duplicated or held back, every delay zero, every probe
     * released in the order sent, and each arrives once. */
    np_impair none = {0};
    np_proxy_set(p, &none, &none);
    int before = t.n;
    run_probes(cl, p, srv, N_IMPAIRED, N_CLEAN, &t);
    assert_int_equal(np_proxy_get_log(p, NP_UP, N_IMPAIRED, log, N_PROBES), N_CLEAN);
    for (int i = 0; i < N_CLEAN; i++) {
        assert_int_equal(log[i].dropped, 0);
        assert_int_equal(log[i].copies, 1);
        assert_int_equal(log[i].reordered[0], 0);
        assert_near_named("delay after switching off", log[i].delay_ms[0], 0, 0);
    }
    n_rel = release_order(log, N_CLEAN, N_IMPAIRED, rel);
    int clean_later = check_release(rel, n_rel, copies, t.a + before, t.n - before);
    fprintf(stderr, "unimpaired: %d of %d arrived, %d released after a later probe's\n",
            t.n - before, N_CLEAN, clean_later);
    assert_int_equal(t.n - before, N_CLEAN);
    assert_int_equal(clean_later, 0);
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
    /* The server echoes each datagram to where it came from: one proxy socket per client.
     * The waits only guard against a hang. */
    for (int i = 0; i < 2; i++) {
        struct pollfd pf = {.fd = srv, .events = POLLIN};
        assert_int_equal(poll(&pf, 1, (int)(HANG_S * 1000)), 1);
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
        assert_int_equal(poll(&pf, 1, (int)(HANG_S * 1000)), 1);
        char b[8] = {0};
        assert_int_equal(recv(fds[i], b, sizeof b, 0), 4);
        assert_string_equal(b, want[i]);
    }
    np_stats st;
    np_proxy_get_stats(p, &st);
    assert_int_equal(st.clients, 2);
    assert_int_equal(st.up.in, 2);
    assert_int_equal(st.down.in, 2);
    assert_near_named("delay scheduled without impairment",
                      st.up.delay_max_ms + st.down.delay_max_ms, 0, 0);
    np_proxy_stop(p);
    close(srv);
    close(c1);
    close(c2);
}

/* The next datagram on fd (the wait only guards against a hang); its length, -1 if none. */
static ssize_t recv_one(int fd, uint8_t *b, size_t cap)
{
    struct pollfd pf = {.fd = fd, .events = POLLIN};
    if (poll(&pf, 1, (int)(HANG_S * 1000)) != 1)
        return -1;
    return recv(fd, b, cap, 0);
}

/* hold_reliable loses each reliable ENet command the first N times it is sent and nothing
 * else. The datagrams are framed by hand from ENet 1.3's protocol.h (not by ENet): a ping
 * (command 5 | 0x80, channel 0xff, sequence 7) alone, then with an acknowledgement (command
 * 1, 8 bytes) before it, an unreliable send (command 7, 8 bytes + payload) and a reliable
 * send (command 6 | 0x80, 6 bytes + payload) of another sequence number. Each datagram is a
 * marker datagram's successor: the proxy keeps the order (no delay), so what arrives after
 * each marker says whether the datagram before it was let through. */
static void held_reliable_commands_get_through_on_the_next_send(void **state)
{
    (void)state;
    uint16_t sport = 0, cport = 0;
    int srv = udp_socket(&sport), cl = udp_socket(&cport);
    np_config cfg = {.to_host = "127.0.0.1", .to_port = sport, .up = {.hold_reliable = 2}};
    np_proxy *p = NULL;
    char err[256];
    assert_int_equal(np_proxy_start(&cfg, &p, err, sizeof err), 0);
    /* The sent-time flag (0x80 in byte 0) and its 2 bytes, then the commands. */
    static const uint8_t ping[] = {0x80, 0x00, 0x12, 0x34, 0x85, 0xff, 0x00, 0x07};
    static const uint8_t ack_ping[] = {0x80, 0x00, 0x12, 0x34, 0x01, 0xff, 0x00, 0x03,
                                       0x00, 0x09, 0x12, 0x30, 0x85, 0xff, 0x00, 0x07};
    static const uint8_t unreliable[] = {0x00, 0x00, 0x07, 0x01, 0x00, 0x00,
                                         0x00, 0x01, 0x00, 0x02, 0xaa, 0xbb};
    static const uint8_t reliable[] = {0x80, 0x00, 0x12, 0x34, 0x86, 0x01, 0x00,
                                       0x08, 0x00, 0x03, 0x01, 0x02, 0x03};
    static const uint8_t marker[] = {'m'};
    struct {
        const uint8_t *d;
        size_t n;
        int through; /* expected */
    } seq[] = {
        {ping, sizeof ping, 0},             /* send 1 of the ping: held */
        {ack_ping, sizeof ack_ping, 0},     /* send 2 (behind an ack): held, ack and all */
        {unreliable, sizeof unreliable, 1}, /* nothing reliable: through, every time */
        {ping, sizeof ping, 1},             /* send 3: through */
        {reliable, sizeof reliable, 0},     /* another command: its own count, send 1 */
        {ack_ping, sizeof ack_ping, 1},     /* the ping's send 4 */
        {reliable, sizeof reliable, 0},     /* send 2 */
        {reliable, sizeof reliable, 1},     /* send 3 */
        {unreliable, sizeof unreliable, 1},
    };
    int n = (int)(sizeof seq / sizeof seq[0]), held = 0;
    for (int i = 0; i < n; i++) {
        send_to(cl, np_proxy_port(p), seq[i].d, seq[i].n);
        send_to(cl, np_proxy_port(p), marker, sizeof marker);
        uint8_t b[64];
        ssize_t r = recv_one(srv, b, sizeof b);
        if (seq[i].through) {
            assert_int_equal(r, (ssize_t)seq[i].n);
            assert_memory_equal(b, seq[i].d, seq[i].n);
            r = recv_one(srv, b, sizeof b);
        } else {
            held++;
        }
        assert_int_equal(r, 1); /* the marker, and nothing before it when held */
    }
    np_stats st;
    np_proxy_get_stats(p, &st);
    assert_int_equal(st.up.held, held);
    assert_int_equal(st.up.dropped, 0);
    np_proxy_stop(p);
    close(srv);
    close(cl);
}

static void impairment_specs_parse(void **state)
{
    (void)state;
    np_impair im = {0};
    assert_int_equal(np_impair_parse("loss=20,delay=100,jitter=30,dup=2,reorder=5", &im), 0);
    assert_dbl_eq(im.loss_pct, 20);
    assert_dbl_eq(im.delay_ms, 100);
    assert_dbl_eq(im.jitter_ms, 30);
    assert_dbl_eq(im.dup_pct, 2);
    assert_dbl_eq(im.reorder_pct, 5);
    assert_int_equal(np_impair_parse("loss=0", &im), 0);
    assert_dbl_eq(im.loss_pct, 0);
    assert_dbl_eq(im.delay_ms, 100);
    assert_int_equal(np_impair_parse("loss=101", &im), -1);
    assert_int_equal(np_impair_parse("speed=3", &im), -1);
    assert_int_equal(np_impair_parse("hold=12", &im), 0);
    assert_int_equal(im.hold_reliable, 12);
    assert_int_equal(np_impair_parse("hold=1.5", &im), -1);
    assert_int_equal(np_impair_parse("delay=-1", &im), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(the_proxy_loses_delays_duplicates_and_reorders_as_configured),
        cmocka_unit_test(replies_go_back_to_the_client_that_asked),
        cmocka_unit_test(held_reliable_commands_get_through_on_the_next_send),
        cmocka_unit_test(impairment_specs_parse),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
