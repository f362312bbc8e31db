/*
 * test_server_handshake.c: the cookie handshake before ENet's connect, at the real
 * crane-server's UDP port. Raw datagrams come from sockets bound to other loopback addresses
 * (127.0.0.2 and up: Linux answers for all of 127/8), which never read what comes back
 * until the end, as spoofed sources could not: ENet CONNECT datagrams with guessed cookies,
 * cookie requests of the right and wrong sizes. The CONNECT datagrams are built here from
 * ENet 1.3's wire layout (its include/enet/protocol.h), not with the server's parser.
 *
 * Checked: no CONNECT without a good cookie gets any answer (so it cannot hold a peer or be
 * amplified), a well-formed request gets exactly one 12-byte reply for its 16 bytes, a real
 * client joins during the flood, and the same raw CONNECT with the cookie from a reply does
 * get ENet's VERIFY_CONNECT (so the dropped ones were dropped for their cookie). Half-open
 * peers of an address do not count against --max-per-address; connected ones do. A client
 * written on ENet itself, as a third party would from docs/protocol.md §2.1, connects only
 * with the cookie, and a one-channel connect is told why it is refused. Nothing
 * here bounds a wall-clock time: the waits only guard against a hang.
 */
#define _POSIX_C_SOURCE 200809L /* sockets */

#include "asserts.h"
#include "client.h"
#include "harness.h"
#include "protocol.h"

#include <enet/enet.h>

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#define SCENARIO CRANE_SOURCE_DIR "/tests/integration/data/quick-lift.json"
#define WAIT_S 30.0 /* only guards against a hang */
#define N_SPOOFED 50
#define PER_SOURCE 8
#define CONNECT_LEN 52 /* ENet header with sent time (4) + CONNECT command (48) */

typedef it_fixture fixture;

static int start(void **state, const char *const *args)
{
    fixture *f = it_fixture_open(sizeof *f, "handshake");
    if (!f || it_fixture_serve(f, args, 15.0) != 0) {
        it_fixture_destroy(f);
        return -1;
    }
    *state = f;
    return 0;
}

static int setup(void **state)
{
    const char *args[] = {"--scenario", SCENARIO, "--stats", "1", NULL};
    return start(state, args);
}

static int setup_two_per_address(void **state)
{
    const char *args[] = {"--scenario", SCENARIO, "--max-per-address", "2", NULL};
    return start(state, args);
}

/* Knuth's MMIX LCG, high half: guessed cookies and connect ids. */
static uint32_t rnd(uint64_t *s)
{
    *s = *s * 6364136223846793005u + 1442695040888963407u;
    return (uint32_t)(*s >> 32);
}

/* A non-blocking UDP socket bound to ip (any port). */
static int bound_socket(const char *ip)
{
    int fd = socket(AF_INET, SOCK_DGRAM, 0);
    assert_int_ge(fd, 0);
    struct sockaddr_in a = {.sin_family = AF_INET};
    assert_int_equal(inet_pton(AF_INET, ip, &a.sin_addr), 1);
    if (bind(fd, (struct sockaddr *)&a, sizeof a) != 0)
        fail_msg("bind %s: cannot bind (the test needs the loopback's 127/8)", ip);
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    return fd;
}

static void to_server(int fd, uint16_t port, const void *buf, size_t len)
{
    struct sockaddr_in to = {.sin_family = AF_INET, .sin_port = htons(port)};
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    assert_int_equal(sendto(fd, buf, len, 0, (struct sockaddr *)&to, sizeof to), (ssize_t)len);
}

static void put_be16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v >> 8);
    p[1] = (uint8_t)v;
}

static void put_be32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (24 - 8 * i));
}

/* An ENet 1.3 CONNECT as enet_host_connect() sends it: header peerID 0x0FFF with the
 * sent-time flag (0x8000), sentTime; command CONNECT (2) | ACKNOWLEDGE (0x80), channel 0xFF,
 * reliable sequence 1; outgoingPeerID 0, session ids 0xFF, mtu 1392, window 32768, 2
 * channels, no bandwidth limits, throttle 5000/2/2, connectID, data. */
static void enet_connect(uint8_t out[CONNECT_LEN], uint32_t connect_id, uint32_t data)
{
    memset(out, 0, CONNECT_LEN);
    put_be16(out, 0x8fff);
    put_be16(out + 2, 1234);
    uint8_t *c = out + 4;
    c[0] = 0x82;
    c[1] = 0xff;
    put_be16(c + 2, 1);
    put_be16(c + 4, 0);
    c[6] = 0xff;
    c[7] = 0xff;
    put_be32(c + 8, 1392);
    put_be32(c + 12, 32768);
    put_be32(c + 16, PROTO_CH_COUNT);
    put_be32(c + 28, 5000);
    put_be32(c + 32, 2);
    put_be32(c + 36, 2);
    put_be32(c + 40, connect_id);
    put_be32(c + 44, data);
}

typedef struct {
    long bytes, datagrams, cookie_replies, verify_connects;
} inbox;

/* Everything waiting on fd, counted; the cookie of the last reply in *cookie. */
static inbox drain(int fd, uint32_t *cookie)
{
    inbox in = {0};
    uint8_t buf[2048];
    ssize_t n;
    while ((n = recv(fd, buf, sizeof buf, MSG_DONTWAIT)) >= 0) {
        in.bytes += n;
        in.datagrams++;
        uint32_t c;
        if (proto_decode_cookie_reply(buf, (size_t)n, &c) == 0) {
            in.cookie_replies++;
            if (cookie)
                *cookie = c;
        }
        /* ENet's VERIFY_CONNECT: command 3 after a 4-byte header. */
        if (n >= 8 && (buf[4] & 0x0f) == 3)
            in.verify_connects++;
    }
    return in;
}

/* Waits (servicing the clients) until fd has a cookie reply; returns its cookie. */
static uint32_t wait_cookie(int fd, cl_client **cls, int n)
{
    uint32_t cookie = 0;
    double deadline = it_now() + WAIT_S;
    while (it_now() < deadline) {
        if (drain(fd, &cookie).cookie_replies > 0)
            return cookie;
        for (int i = 0; i < n; i++)
            cl_client_service(cls[i], 1);
        if (n == 0)
            it_sleep(0.002);
    }
    fail_msg("no cookie reply");
    return 0;
}

static int joined(cl_client *cl)
{
    return cl_client_state(cl) == CL_STATE_JOINED && cl_client_latest(cl) != NULL;
}

static void service_for(cl_client **cls, int n, double s)
{
    double end = it_now() + s;
    while (it_now() < end)
        for (int i = 0; i < n; i++)
            cl_client_service(cls[i], 1);
}

/* The value of the last "key=NUMBER" in the file, or -1. */
static double last_stat(const char *path, const char *key)
{
    char *t = it_read_file(path, NULL);
    if (!t)
        return -1;
    char pat[64];
    snprintf(pat, sizeof pat, " %s=", key);
    double v = -1;
    for (const char *p = strstr(t, pat); p; p = strstr(p + 1, pat))
        v = strtod(p + strlen(pat), NULL);
    free(t);
    return v;
}

static void spoofed_connects_get_nothing_and_a_real_client_joins(void **state)
{
    fixture *f = *state;
    uint64_t seed = 0x5eed;
    int fds[N_SPOOFED + 1];
    long sent_bytes[N_SPOOFED + 1];
    uint8_t dg[CONNECT_LEN];
    /* Sources 127.0.0.2 .. 127.0.0.51, and one on 127.0.0.1, the real client's address. */
    for (int s = 0; s <= N_SPOOFED; s++) {
        char ip[32];
        snprintf(ip, sizeof ip, "127.0.0.%d", s == N_SPOOFED ? 1 : s + 2);
        fds[s] = bound_socket(ip);
        sent_bytes[s] = 0;
        for (int i = 0; i < PER_SOURCE; i++) {
            enet_connect(dg, rnd(&seed), rnd(&seed));
            to_server(fds[s], f->srv.port, dg, sizeof dg);
            sent_bytes[s] += CONNECT_LEN;
        }
        /* A cookie request, one a byte short, one with its padding not zero: only the
         * first is answered. */
        uint8_t req[PROTO_COOKIE_REQUEST_LEN];
        assert_int_equal(proto_encode_cookie_request(req, sizeof req), PROTO_COOKIE_REQUEST_LEN);
        to_server(fds[s], f->srv.port, req, sizeof req);
        to_server(fds[s], f->srv.port, req, sizeof req - 1);
        req[15] = 1;
        to_server(fds[s], f->srv.port, req, sizeof req);
        sent_bytes[s] += 3 * PROTO_COOKIE_REQUEST_LEN - 1;
    }

    /* A real client joins while the flood's peers would be half-open. */
    char err[256];
    cl_client *cl = NULL;
    cl_config cfg = {.host = "127.0.0.1",
                     .port = f->srv.port,
                     .code = it_server_code(&f->srv, "observer", NULL),
                     .name = "crew"};
    assert_int_equal(cl_client_create(&cfg, &cl, err, sizeof err), 0);
    double deadline = it_now() + WAIT_S;
    while (!joined(cl) && it_now() < deadline)
        cl_client_service(cl, 5);
    assert_int_equal(cl_client_state(cl), CL_STATE_JOINED);

    /* The positive control: the same CONNECT with the cookie of a reply is answered. */
    int good = bound_socket("127.0.0.60");
    uint8_t req[PROTO_COOKIE_REQUEST_LEN];
    proto_encode_cookie_request(req, sizeof req);
    to_server(good, f->srv.port, req, sizeof req);
    uint32_t cookie = wait_cookie(good, &cl, 1);
    enet_connect(dg, 0x1234567, cookie);
    to_server(good, f->srv.port, dg, sizeof dg);
    inbox g = {0};
    deadline = it_now() + WAIT_S;
    while (g.verify_connects == 0 && it_now() < deadline) {
        cl_client_service(cl, 5);
        inbox d = drain(good, NULL);
        g.verify_connects += d.verify_connects;
        g.bytes += d.bytes;
    }
    assert_int_equal(g.verify_connects, 1);
    fprintf(stderr, "good cookie: VERIFY_CONNECT %ld bytes for a %d-byte CONNECT\n", g.bytes,
            CONNECT_LEN);
    assert_in_range(g.bytes, 1, CONNECT_LEN);

    /* ENet would have resent a VERIFY_CONNECT for an accepted CONNECT after about 0.5 s:
     * 1.5 s more of serving shows any. */
    service_for(&cl, 1, 1.5);
    long total_sent = 0, total_back = 0;
    for (int s = 0; s <= N_SPOOFED; s++) {
        inbox in = drain(fds[s], NULL);
        if (in.verify_connects != 0 || in.datagrams != 1 || in.cookie_replies != 1)
            fail_msg("source %d: %ld datagrams back (%ld cookie replies, %ld VERIFY_CONNECT), "
                     "want just 1 cookie reply",
                     s, in.datagrams, in.cookie_replies, in.verify_connects);
        assert_int_equal(in.bytes, PROTO_COOKIE_REPLY_LEN);
        total_sent += sent_bytes[s];
        total_back += in.bytes;
        close(fds[s]);
    }
    close(good);
    fprintf(stderr,
            "flood: %d CONNECTs and %d cookie requests (%ld bytes) from %d sources: %ld "
            "bytes back, amplification %.3f\n",
            (N_SPOOFED + 1) * PER_SOURCE, (N_SPOOFED + 1) * 3, total_sent, N_SPOOFED + 1,
            total_back, (double)total_back / (double)total_sent);
    assert_lt((double)total_back / (double)total_sent, 1.0);
    assert_int_equal(joined(cl), 1);
    cl_client_destroy(cl);

    /* The server counted every CONNECT it dropped (the final stats line at the stop). */
    assert_int_equal(it_server_stop(&f->ps, &f->srv, WAIT_S), 0);
    assert_int_equal(last_stat(f->srv.err_path, "connect_dropped"), (N_SPOOFED + 1) * PER_SOURCE);
    assert_int_equal(last_stat(f->srv.err_path, "cookie_bad"), (N_SPOOFED + 1) * 2);
}

/* Issue 17 item 3 (docs/protocol.md §2, §2.1): an address that has no cookie gets no reply
 * but the cookie reply, and that only for exactly a request, 12 bytes for 16. Each datagram
 * below comes from a socket of its own on its own address (127.0.0.70 and up), so what comes
 * back is charged to it: the first messages the issue measured before the handshake existed
 * (0 and 1 byte, a 6-byte hello, which got 19-28-byte REJECTs), ENet commands addressed to no
 * peer (a PING, a reliable SEND), cookie requests one byte short and long, of kind 2, of
 * version 2, with the padding not zero, and a 1,400-byte datagram of ff ff. */
static void before_a_cookie_no_reply_is_larger_than_the_request(void **state)
{
    fixture *f = *state;
    uint8_t req[PROTO_COOKIE_REQUEST_LEN];
    assert_int_equal(proto_encode_cookie_request(req, sizeof req), PROTO_COOKIE_REQUEST_LEN);
    enum { N_DG = 12, MAX_DG = 1400 };
    static uint8_t dg[N_DG][MAX_DG];
    size_t len[N_DG];
    memset(dg, 0, sizeof dg);
    int d = 0;
    len[d++] = 0;
    dg[d][0] = 0x43;
    len[d++] = 1;
    memcpy(dg[d], (uint8_t[]){0x43, MSG_HELLO, PROTO_VERSION & 0xff, PROTO_VERSION >> 8, 1, 'x'},
           6);
    len[d++] = 6;
    /* ENet header for no peer (0x0FFF) with the sent time, then PING (5 | ACKNOWLEDGE). */
    memcpy(dg[d], (uint8_t[]){0x8f, 0xff, 0x04, 0xd2, 0x85, 0xff, 0x00, 0x01}, 8);
    len[d++] = 8;
    /* SEND_RELIABLE (6 | ACKNOWLEDGE) on channel 0, 16 bytes of a hello. */
    memcpy(dg[d], (uint8_t[]){0x8f, 0xff, 0x04, 0xd2, 0x86, 0x00, 0x00, 0x01, 0x00, 0x10}, 10);
    memcpy(dg[d] + 10,
           (uint8_t[]){0x43, MSG_HELLO, PROTO_VERSION & 0xff, 0, 4, '1', '1', '1', '1', 4, 'o', 'l',
                       'g', 'a', 0, 0},
           16);
    len[d++] = 26;
    memcpy(dg[d], req, sizeof req);
    len[d++] = sizeof req - 1;
    memcpy(dg[d], req, sizeof req);
    len[d++] = sizeof req + 1;
    memcpy(dg[d], req, sizeof req);
    dg[d][4] = 2;
    len[d++] = sizeof req;
    memcpy(dg[d], req, sizeof req);
    dg[d][5] = 2;
    len[d++] = sizeof req;
    memcpy(dg[d], req, sizeof req);
    dg[d][6] = 1;
    len[d++] = sizeof req;
    memset(dg[d], 0xff, MAX_DG);
    len[d++] = MAX_DG;
    memcpy(dg[d], req, sizeof req); /* the one that is answered */
    len[d++] = sizeof req;
    assert_int_equal(d, N_DG);
    int fds[N_DG];
    for (int i = 0; i < N_DG; i++) {
        char ip[32];
        snprintf(ip, sizeof ip, "127.0.0.%d", 70 + i);
        fds[i] = bound_socket(ip);
        to_server(fds[i], f->srv.port, dg[i], len[i]);
    }
    /* The answer to the last one shows the server has read them all (one socket, in order
     * of arrival); 1 s more shows any late reply (ENet resends after about 0.5 s). */
    inbox answered = {0};
    double deadline = it_now() + WAIT_S;
    while (answered.cookie_replies == 0 && it_now() < deadline) {
        inbox in = drain(fds[N_DG - 1], NULL);
        answered.bytes += in.bytes;
        answered.datagrams += in.datagrams;
        answered.cookie_replies += in.cookie_replies;
        it_sleep(0.002);
    }
    it_sleep(1.0);
    long sent = 0, back = 0;
    for (int i = 0; i < N_DG; i++) {
        inbox in = drain(fds[i], NULL);
        if (i == N_DG - 1) {
            in.bytes += answered.bytes;
            in.datagrams += answered.datagrams;
            assert_int_equal(in.datagrams, 1);
            assert_int_equal(in.bytes, PROTO_COOKIE_REPLY_LEN);
            assert_int_le(in.bytes, (long)len[i]);
        } else if (in.datagrams != 0) {
            fail_msg("datagram %d (%zu bytes): %ld datagrams, %ld bytes back, want none", i, len[i],
                     in.datagrams, in.bytes);
        }
        sent += (long)len[i];
        back += in.bytes;
        close(fds[i]);
    }
    fprintf(stderr, "before a cookie: %d datagrams, %ld bytes in, %ld bytes back\n", N_DG, sent,
            back);
    assert_int_equal(back, PROTO_COOKIE_REPLY_LEN);
}

/* The number right after `phrase` in docs/NAME, whose runs of white space (line breaks
 * included) count as one space; fails the test when the phrase is not there. */
static long doc_number_after(const char *name, const char *phrase)
{
    char path[512];
    snprintf(path, sizeof path, "%s/docs/%s", CRANE_SOURCE_DIR, name);
    char *t = it_read_file(path, NULL);
    if (!t)
        fail_msg("cannot read %s", path);
    size_t w = 0;
    for (size_t r = 0; t[r]; r++) {
        int sp = t[r] == ' ' || t[r] == '\n' || t[r] == '\t';
        if (sp && w > 0 && t[w - 1] == ' ')
            continue;
        t[w++] = sp ? ' ' : t[r];
    }
    t[w] = 0;
    const char *p = strstr(t, phrase);
    if (!p) {
        free(t);
        fail_msg("docs/%s no longer says \"%s\"", name, phrase);
    }
    char *end = NULL;
    long v = strtol(p + strlen(phrase), &end, 10);
    int ok = end != p + strlen(phrase);
    free(t);
    if (!ok)
        fail_msg("docs/%s: no number after \"%s\"", name, phrase);
    return v;
}

/* Issue 17 item 6 (docs/protocol.md §10, docs/server.md's command line): a server started
 * without --snapshot-hz, --tick or --operator-hz tells a viewer in its WELCOME the viewers'
 * default snapshot rate the documents give, and an operator the tick rate they give. The
 * numbers are read from the documents, so a change of either side fails here. */
static void the_welcome_has_the_documented_default_rates(void **state)
{
    fixture *f = *state;
    long viewer_hz = doc_number_after("protocol.md", "viewers at the snapshot rate (default ");
    long operator_hz =
        doc_number_after("protocol.md", "operators get a snapshot every tick (default ");
    assert_int_equal(doc_number_after("server.md", "| `--snapshot-hz HZ` | "), viewer_hz);
    assert_int_equal(doc_number_after("server.md", "| `--tick HZ` | "), operator_hz);
    const char *roles[2] = {"observer", "operator"};
    long want[2] = {viewer_hz, operator_hz};
    for (int i = 0; i < 2; i++) {
        char err[256];
        cl_client *cl = NULL;
        cl_config cfg = {.host = "127.0.0.1",
                         .port = f->srv.port,
                         .code = it_server_code(&f->srv, roles[i], NULL),
                         .name = roles[i]};
        assert_non_null(cfg.code);
        assert_int_equal(cl_client_create(&cfg, &cl, err, sizeof err), 0);
        double deadline = it_now() + WAIT_S;
        while (cl_client_state(cl) == CL_STATE_CONNECTING && it_now() < deadline)
            cl_client_service(cl, 5);
        assert_int_equal(cl_client_state(cl), CL_STATE_JOINED);
        const cl_welcome *w = cl_client_welcome(cl);
        assert_non_null(w);
        fprintf(stderr, "%s: snapshot_hz %d (documented %ld), tick_hz %d\n", roles[i],
                w->snapshot_hz, want[i], w->tick_hz);
        assert_int_equal(w->snapshot_hz, want[i]);
        assert_int_equal(w->tick_hz, operator_hz);
        cl_client_destroy(cl);
    }
}

/* With --max-per-address 2: ten half-open peers of 127.0.0.1 (CONNECTs with good cookies that
 * never acknowledge the VERIFY_CONNECT) do not keep two clients from joining from the same
 * address; a third connected one is refused for the address. */
static void half_open_peers_do_not_count_against_an_address(void **state)
{
    fixture *f = *state;
    int fds[10];
    for (int i = 0; i < 10; i++) {
        fds[i] = bound_socket("127.0.0.1");
        uint8_t req[PROTO_COOKIE_REQUEST_LEN], dg[CONNECT_LEN];
        proto_encode_cookie_request(req, sizeof req);
        to_server(fds[i], f->srv.port, req, sizeof req);
        uint32_t cookie = wait_cookie(fds[i], NULL, 0);
        enet_connect(dg, 0x7000 + (uint32_t)i, cookie);
        to_server(fds[i], f->srv.port, dg, sizeof dg);
    }
    for (int i = 0; i < 10; i++) {
        double deadline = it_now() + WAIT_S;
        long v = 0;
        while (v == 0 && it_now() < deadline) {
            v = drain(fds[i], NULL).verify_connects;
            it_sleep(0.002);
        }
        assert_int_equal(v, 1); /* half-open on the server */
    }
    char err[256];
    cl_client *cls[3] = {NULL, NULL, NULL};
    const char *roles[3] = {"observer", "signal", "instructor"};
    for (int i = 0; i < 3; i++) {
        cl_config cfg = {.host = "127.0.0.1",
                         .port = f->srv.port,
                         .code = it_server_code(&f->srv, roles[i], NULL),
                         .name = roles[i]};
        assert_int_equal(cl_client_create(&cfg, &cls[i], err, sizeof err), 0);
        double deadline = it_now() + WAIT_S;
        while (cl_client_state(cls[i]) == CL_STATE_CONNECTING && it_now() < deadline)
            for (int k = 0; k <= i; k++)
                cl_client_service(cls[k], 2);
    }
    assert_int_equal(cl_client_state(cls[0]), CL_STATE_JOINED);
    assert_int_equal(cl_client_state(cls[1]), CL_STATE_JOINED);
    assert_int_equal(cl_client_state(cls[2]), CL_STATE_REJECTED);
    assert_int_equal(cl_client_reject(cls[2])->reason, REJECT_SERVER_FULL);
    assert_string_equal(cl_client_reject(cls[2])->text, "too many connections from this address");
    for (int i = 0; i < 3; i++)
        cl_client_destroy(cls[i]);
    for (int i = 0; i < 10; i++)
        close(fds[i]);
}

/* ENet event of `type` within the guard time, or 0. */
static int enet_wait_for(ENetHost *h, ENetEventType type, ENetEvent *ev, double s)
{
    double deadline = it_now() + s;
    while (it_now() < deadline)
        if (enet_host_service(h, ev, 5) > 0) {
            if (ev->type == type)
                return 1;
            if (ev->type == ENET_EVENT_TYPE_RECEIVE)
                enet_packet_destroy(ev->packet);
        }
    return 0;
}

/* A cookie for host h's socket from the server at srv, asked for every 200 ms as
 * docs/protocol.md §2.1 says (fails the test after the guard time). */
static uint32_t enet_cookie(ENetHost *h, const ENetAddress *srv)
{
    uint8_t req[PROTO_COOKIE_REQUEST_LEN], rep[64];
    proto_encode_cookie_request(req, sizeof req);
    ENetBuffer b = {.data = req, .dataLength = sizeof req};
    uint32_t cookie = 0;
    int got = 0;
    double deadline = it_now() + WAIT_S;
    while (!got && it_now() < deadline) {
        assert_int_equal(enet_socket_send(h->socket, srv, &b, 1), (int)sizeof req);
        enet_uint32 cond = ENET_SOCKET_WAIT_RECEIVE;
        if (enet_socket_wait(h->socket, &cond, 200) == 0 && (cond & ENET_SOCKET_WAIT_RECEIVE)) {
            ENetAddress from;
            ENetBuffer rb = {.data = rep, .dataLength = sizeof rep};
            int n = enet_socket_receive(h->socket, &from, &rb, 1);
            got = n > 0 && proto_decode_cookie_reply(rep, (size_t)n, &cookie) == 0;
        }
    }
    assert_int_equal(got, 1);
    return cookie;
}

static void an_enet_client_needs_the_cookie_and_two_channels(void **state)
{
    fixture *f = *state;
    assert_int_equal(enet_initialize(), 0);
    ENetHost *h = enet_host_create(NULL, 1, PROTO_CH_COUNT, 0, 0);
    assert_non_null(h);
    ENetAddress srv = {.port = f->srv.port};
    assert_int_equal(enet_address_set_host_ip(&srv, "127.0.0.1"), 0);
    ENetEvent ev;
    /* Connect data 0, as before the handshake: dropped, so ENet never connects (it gives up
     * after its own retries; 2 s of them show that nothing came back). */
    ENetPeer *p = enet_host_connect(h, &srv, PROTO_CH_COUNT, 0);
    assert_non_null(p);
    assert_int_equal(enet_wait_for(h, ENET_EVENT_TYPE_CONNECT, &ev, 2.0), 0);
    assert_int_equal(p->state, ENET_PEER_STATE_CONNECTING);
    enet_peer_reset(p);

    /* The cookie from the host's own socket, then a one-channel connect with it. */
    uint32_t cookie = enet_cookie(h, &srv);
    p = enet_host_connect(h, &srv, 1, cookie);
    assert_non_null(p);
    assert_int_equal(enet_wait_for(h, ENET_EVENT_TYPE_CONNECT, &ev, WAIT_S), 1);
    assert_int_equal(enet_wait_for(h, ENET_EVENT_TYPE_RECEIVE, &ev, WAIT_S), 1);
    msg_reject r;
    assert_int_equal(proto_decode_reject(ev.packet->data, ev.packet->dataLength, &r), 0);
    enet_packet_destroy(ev.packet);
    assert_int_equal(r.reason, REJECT_MALFORMED);
    assert_string_equal(r.text, "connect with 2 channels, not 1");
    assert_int_equal(enet_wait_for(h, ENET_EVENT_TYPE_DISCONNECT, &ev, WAIT_S), 1);
    enet_host_destroy(h);
    enet_deinitialize();
}

/* Services h for s seconds, adding the REJECTs received to *rejected and the disconnects
 * to *gone. */
static void serve_for(ENetHost *h, double s, int *rejected, int *gone)
{
    ENetEvent ev;
    double until = it_now() + s;
    while (it_now() < until)
        if (enet_host_service(h, &ev, 5) > 0) {
            if (ev.type == ENET_EVENT_TYPE_RECEIVE) {
                *rejected += proto_peek_type(ev.packet->data, ev.packet->dataLength) == MSG_REJECT;
                enet_packet_destroy(ev.packet);
            }
            *gone += ev.type == ENET_EVENT_TYPE_DISCONNECT;
        }
}

/* Issue 17 item 15 (docs/protocol.md §10): a message larger than the server's ENet maximum
 * packet size (the "max packet N bytes" it logs) is dropped by ENet before the server sees
 * it and is not counted; messages over 512 bytes that do arrive are bad ones, and the 51st
 * kicks. An observer on ENet itself sends 20 messages of N + 1 bytes (unreliable fragments
 * on the state channel, so that nothing waits for their acknowledgement), is still joined
 * 1 s later, then sends 50 reliable 513-byte messages, is still joined 1 s later, and is
 * kicked by the 51st; the server's counters at the disconnect say 52 messages (the hello and
 * the 51), 51 bad. The 1 s waits only let the messages arrive (the unit test checks the
 * window's edge): the 51 bad ones fall in one 10 s window unless the machine stalls. */
static void oversized_messages_are_dropped_uncounted_and_513_bytes_count(void **state)
{
    fixture *f = *state;
    char *err_log = it_read_file(f->srv.err_path, NULL);
    assert_non_null(err_log);
    const char *mp = strstr(err_log, "max packet ");
    assert_non_null(mp);
    long max_packet = strtol(mp + strlen("max packet "), NULL, 10);
    free(err_log);
    assert_int_ge(max_packet, 8192);

    assert_int_equal(enet_initialize(), 0);
    ENetHost *h = enet_host_create(NULL, 1, PROTO_CH_COUNT, 0, 0);
    assert_non_null(h);
    ENetAddress srv = {.port = f->srv.port};
    assert_int_equal(enet_address_set_host_ip(&srv, "127.0.0.1"), 0);
    uint32_t cookie = enet_cookie(h, &srv);
    ENetPeer *p = enet_host_connect(h, &srv, PROTO_CH_COUNT, cookie);
    assert_non_null(p);
    ENetEvent ev;
    assert_int_equal(enet_wait_for(h, ENET_EVENT_TYPE_CONNECT, &ev, WAIT_S), 1);
    msg_hello hello = {.version = PROTO_VERSION};
    snprintf(hello.code, sizeof hello.code, "%s", it_server_code(&f->srv, "observer", NULL));
    snprintf(hello.name, sizeof hello.name, "oversize");
    uint8_t buf[128];
    int n = proto_encode_hello(buf, sizeof buf, &hello);
    assert_int_gt(n, 0);
    enet_peer_send(p, PROTO_CH_CONTROL,
                   enet_packet_create(buf, (size_t)n, ENET_PACKET_FLAG_RELIABLE));
    int welcomed = 0;
    double deadline = it_now() + WAIT_S;
    while (!welcomed && enet_wait_for(h, ENET_EVENT_TYPE_RECEIVE, &ev, deadline - it_now())) {
        welcomed = proto_peek_type(ev.packet->data, ev.packet->dataLength) == MSG_WELCOME;
        enet_packet_destroy(ev.packet);
    }
    assert_int_equal(welcomed, 1);

    uint8_t *big = calloc(1, (size_t)max_packet + 1);
    assert_non_null(big);
    big[0] = PROTO_MAGIC;
    big[1] = MSG_ACK;
    uint32_t sent_before = h->totalSentData;
    for (int i = 0; i < 20; i++)
        assert_int_equal(enet_peer_send(p, PROTO_CH_STATE,
                                        enet_packet_create(big, (size_t)max_packet + 1,
                                                           ENET_PACKET_FLAG_UNRELIABLE_FRAGMENT)),
                         0);
    int rejected = 0, gone = 0;
    serve_for(h, 1.0, &rejected, &gone);
    /* They did go out (20 x N + 1 bytes, plus headers). */
    assert_int_ge((long)(h->totalSentData - sent_before), 20 * (max_packet + 1));
    assert_int_equal(rejected, 0);
    assert_int_equal(gone, 0);
    assert_int_equal(p->state, ENET_PEER_STATE_CONNECTED);

    /* 50 bad ones keep the seat (70 would not, had the 20 been counted), the 51st kicks. */
    for (int i = 0; i < 50; i++)
        enet_peer_send(
            p, PROTO_CH_CONTROL,
            enet_packet_create(big, PROTO_MAX_CLIENT_MSG + 1, ENET_PACKET_FLAG_RELIABLE));
    serve_for(h, 1.0, &rejected, &gone);
    assert_int_equal(rejected, 0);
    assert_int_equal(gone, 0);
    enet_peer_send(p, PROTO_CH_CONTROL,
                   enet_packet_create(big, PROTO_MAX_CLIENT_MSG + 1, ENET_PACKET_FLAG_RELIABLE));
    free(big);
    msg_reject r = {0};
    deadline = it_now() + WAIT_S;
    while (!gone && it_now() < deadline)
        if (enet_host_service(h, &ev, 5) > 0) {
            if (ev.type == ENET_EVENT_TYPE_RECEIVE) {
                if (proto_peek_type(ev.packet->data, ev.packet->dataLength) == MSG_REJECT)
                    assert_int_equal(
                        proto_decode_reject(ev.packet->data, ev.packet->dataLength, &r), 0);
                enet_packet_destroy(ev.packet);
            }
            gone = ev.type == ENET_EVENT_TYPE_DISCONNECT;
        }
    assert_int_equal(gone, 1);
    assert_int_equal(r.reason, REJECT_KICKED);
    assert_string_equal(r.text, "too many malformed messages");
    enet_host_destroy(h);
    enet_deinitialize();

    /* The server's counters for the client, logged at its disconnect. */
    char *line = NULL;
    deadline = it_now() + WAIT_S;
    while (!line && it_now() < deadline) {
        char *t = it_read_file(f->srv.err_path, NULL);
        const char *c = t ? strstr(t, "'oversize' (") : NULL;
        c = c ? strstr(c, "disconnected: ") : NULL;
        if (c) {
            const char *e = strchr(c, '\n');
            line = strndup(c, e ? (size_t)(e - c) : strlen(c));
        }
        free(t);
        if (!line)
            it_sleep(0.01);
    }
    assert_non_null(line);
    fprintf(stderr, "max packet %ld bytes; server: %s\n", max_packet, line);
    assert_prefix(line, "disconnected: 52 messages, 51 bad,");
    free(line);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(spoofed_connects_get_nothing_and_a_real_client_joins, setup,
                                        it_fixture_teardown),
        cmocka_unit_test_setup_teardown(before_a_cookie_no_reply_is_larger_than_the_request, setup,
                                        it_fixture_teardown),
        cmocka_unit_test_setup_teardown(the_welcome_has_the_documented_default_rates, setup,
                                        it_fixture_teardown),
        cmocka_unit_test_setup_teardown(half_open_peers_do_not_count_against_an_address,
                                        setup_two_per_address, it_fixture_teardown),
        cmocka_unit_test_setup_teardown(an_enet_client_needs_the_cookie_and_two_channels, setup,
                                        it_fixture_teardown),
        cmocka_unit_test_setup_teardown(
            oversized_messages_are_dropped_uncounted_and_513_bytes_count, setup,
            it_fixture_teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
