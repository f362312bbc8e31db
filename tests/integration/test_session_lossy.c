/*
 * test_session_lossy.c: links that keep their seat, against the real crane-server, with
 * viewers that reach it through the UDP impairment proxy (tests/support/netproxy.c).
 *
 *  - A viewer whose welcome is held back (everything towards it lost for 0.8 s after its
 *    hello, then 20 % loss and 100 +- 30 ms each way) shows, from its first view on, a
 *    state less than 300 ms older than the newest it received: the interpolation clock
 *    starts from the snapshots, not from a retransmitted welcome.
 *  - Six viewers through 20 % loss each way (100 +- 30 ms, 2 % duplicates, 5 % reordered)
 *    while the scripted lift runs: none is dropped, each gets every event the direct
 *    observer gets, once and in order. (`make bench`'s soak runs the same for 10 minutes:
 *    CRANE_LOSSY_SOAK_S=600.)
 *  - Every reliable command is lost the first 14 times it is sent, each way: both ends resend
 *    it once a second and wait long enough, so the link keeps its seat.
 *  - The server and its client are held up together for 4 s (a stall of the machine): nobody
 *    is dropped for the silence of the stall.
 *  - The client's clock jumps 8 s (its own stall) while the server is quiet: it does not say
 *    the server stopped answering.
 *  - The server is killed: a viewer says the server stopped answering and keeps its last
 *    state.
 *
 * The checks are on what the code decided (views, events, states); the waits only guard
 * against a hang, and the run lengths are counted in server ticks.
 */
#define _POSIX_C_SOURCE 200809L /* kill(), clock_gettime() */

#include "asserts.h"
#include "client.h"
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
#include <signal.h>
#include <sys/socket.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define DATA CRANE_SOURCE_DIR "/tests/integration/data/"
#define WAIT_S 60.0 /* only guards against a hang */
#define N_VIEWERS 6
#define MAX_EV 512

typedef struct {
    it_fixture it;
    np_proxy *px;
} fixture;

static const np_impair lossy = {
    .loss_pct = 20, .delay_ms = 100, .jitter_ms = 30, .dup_pct = 2, .reorder_pct = 5};

static int setup(void **state)
{
    fixture *f = it_fixture_create(sizeof *f, "lossy", DATA "quick-lift.json");
    if (!f)
        return -1;
    char err[512];
    np_config pc = {.to_host = "127.0.0.1",
                    .to_port = f->it.srv.port,
                    .seed = 23,
                    .up = lossy,
                    .down = lossy};
    if (np_proxy_start(&pc, &f->px, err, sizeof err) != 0) {
        fprintf(stderr, "proxy: %s\n", err);
        it_fixture_destroy(f); /* cmocka runs no teardown after a failed setup */
        return -1;
    }
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    fixture *f = *state;
    np_proxy_stop(f->px);
    it_fixture_destroy(f);
    return 0;
}

static cl_client *viewer(const fixture *f, uint16_t port, const char *name, int manual_hello)
{
    char err[256];
    cl_client *cl = NULL;
    cl_config cfg = {.host = "127.0.0.1",
                     .port = port,
                     .code = it_server_code(&f->it.srv, "observer", NULL),
                     .name = name,
                     .manual_hello = manual_hello};
    assert_int_equal(cl_client_create(&cfg, &cl, err, sizeof err), 0);
    return cl;
}

/* Server time of the newest snapshot received minus the render time of the view shown now:
 * how old the state on screen is against the newest one the client has; NAN without a view. */
static double view_age(cl_client *cl)
{
    proto_view v;
    double rt;
    const proto_state *latest = cl_client_latest(cl);
    if (!latest || cl_client_view(cl, &v, &rt) != 0)
        return NAN;
    return (double)latest->tick * cl_client_welcome(cl)->dt - rt;
}

/* Session ticks in `seconds` of server time (a tick is one physics step: the welcome's dt). */
static uint32_t ticks_in(cl_client *cl, double seconds)
{
    return (uint32_t)lround(seconds / cl_client_welcome(cl)->dt);
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void a_late_welcome_does_not_set_the_view_behind(void **state)
{
    fixture *f = *state;
    cl_client *cl = viewer(f, np_proxy_port(f->px), "late", 1);
    msg_hello h = {.version = PROTO_VERSION};
    snprintf(h.code, sizeof h.code, "%s", it_server_code(&f->it.srv, "observer", NULL));
    snprintf(h.name, sizeof h.name, "late");
    uint8_t buf[PROTO_MAX_CLIENT_MSG];
    int len = proto_encode_hello(buf, sizeof buf, &h);
    double deadline = it_now() + WAIT_S;
    int sent = CL_ESTATE;
    while (sent == CL_ESTATE && it_now() < deadline) {
        cl_client_service(cl, 2);
        sent = cl_client_send_raw(cl, PROTO_CH_CONTROL, buf, (size_t)len, 1);
    }
    assert_int_equal(sent, 0);
    cl_client_service(cl, 0); /* the hello goes out */
    /* The welcome's first copies are lost: ENet resends it, seconds' worth of doubling
     * timeouts capped at 1 s, after its tick was stamped. */
    const np_impair blackout = {.loss_pct = 100};
    np_proxy_set(f->px, NULL, &blackout);
    double until = it_now() + 0.8;
    while (it_now() < until)
        cl_client_service(cl, 5);
    np_proxy_set(f->px, NULL, &lossy);
    while (cl_client_state(cl) == CL_STATE_CONNECTING && it_now() < deadline)
        cl_client_service(cl, 5);
    assert_int_equal(cl_client_state(cl), CL_STATE_JOINED);

    /* From the first view on, for 5 s of server time. */
    static double ages[4096];
    double worst = 0, first = NAN, excess = -1;
    int samples = 0;
    uint32_t t0 = 0;
    const cl_interp *ip = cl_client_interp(cl);
    while (it_now() < deadline) {
        cl_client_service(cl, 5);
        double age = view_age(cl);
        if (isnan(age))
            continue;
        if (isnan(first)) {
            first = age;
            t0 = cl_client_latest(cl)->tick;
        }
        worst = fmax(worst, age);
        excess = fmax(excess, age - cl_interp_delay(ip));
        if (samples < (int)(sizeof ages / sizeof ages[0]))
            ages[samples++] = age;
        if (cl_client_latest(cl)->tick >= t0 + ticks_in(cl, 5.0))
            break;
    }
    assert_int_gt(samples, 0);
    qsort(ages, (size_t)samples, sizeof ages[0], cmp_double);
    double p95 = ages[(samples * 95) / 100];
    fprintf(stderr,
            "late welcome: first view %.0f ms old, p95 %.0f ms, worst %.0f ms over %d samples "
            "(at most %.0f ms over the delay); delay %.0f ms, jitter %.1f ms\n",
            1000 * first, 1000 * p95, 1000 * worst, samples, 1000 * excess,
            1000 * cl_interp_delay(ip), 1000 * ip->jitter);
    assert_lt(p95, 0.3);
    assert_int_equal(cl_client_state(cl), CL_STATE_JOINED);
    cl_client_destroy(cl);
}

typedef struct {
    uint32_t seq[MAX_EV];
    int type[MAX_EV];
    int n, dups, out_of_order;
} evlog;

static void drain_events(cl_client *cl, evlog *l)
{
    msg_event e;
    while (cl_client_next_event(cl, &e)) {
        if (l->n > 0 && e.seq <= l->seq[l->n - 1]) {
            if (e.seq == l->seq[l->n - 1])
                l->dups++;
            else
                l->out_of_order++;
            continue;
        }
        if (l->n < MAX_EV) {
            l->seq[l->n] = e.seq;
            l->type[l->n] = e.type;
            l->n++;
        }
    }
}

static void six_viewers_through_twenty_percent_loss_keep_their_seats(void **state)
{
    fixture *f = *state;
    cl_client *direct = viewer(f, f->it.srv.port, "direct", 0);
    cl_client *v[N_VIEWERS];
    for (int i = 0; i < N_VIEWERS; i++) {
        char name[32];
        snprintf(name, sizeof name, "lossy-%d", i);
        v[i] = viewer(f, np_proxy_port(f->px), name, 0);
    }
    /* Everyone joins (through the loss: the join is part of what is tested). */
    double deadline = it_now() + WAIT_S;
    int joined = 0;
    while (joined < N_VIEWERS + 1 && it_now() < deadline) {
        joined = cl_client_state(direct) == CL_STATE_JOINED;
        cl_client_service(direct, 1);
        for (int i = 0; i < N_VIEWERS; i++) {
            cl_client_service(v[i], 1);
            joined += cl_client_state(v[i]) == CL_STATE_JOINED;
        }
    }
    for (int i = 0; i < N_VIEWERS; i++)
        if (cl_client_state(v[i]) != CL_STATE_JOINED)
            fprintf(stderr, "lossy-%d did not join: %s\n", i, cl_client_reason(v[i]));
    assert_int_equal(joined, N_VIEWERS + 1);

    /* The scripted lift, by a directly connected operator. */
    const char *op_args[] = {"--script", DATA "quick-lift.script", "--duration", "120", NULL};
    pid_t op = it_client_start(&f->it.ps, f->it.srv.port,
                               it_server_code(&f->it.srv, "operator", "TC1"), "op", f->it.dir,
                               op_args);
    assert_int_gt(op, 0);
    const char *soak = getenv("CRANE_LOSSY_SOAK_S");
    double run_s = soak ? atof(soak) : 12.0;
    uint32_t t0 = 0;
    evlog ld = {0}, lv[N_VIEWERS];
    memset(lv, 0, sizeof lv);
    deadline = it_now() + run_s * 3 + WAIT_S;
    /* For the report: the longest the machine held this loop up, and per viewer the longest
     * it went without sending an ACK or receiving a snapshot (wall time). */
    double last_round = it_now(), longest_round = 0;
    double ack_at[N_VIEWERS], snap_at[N_VIEWERS], ack_gap[N_VIEWERS] = {0},
                                                    snap_gap[N_VIEWERS] = {0};
    uint64_t acks[N_VIEWERS], snaps[N_VIEWERS];
    int service_errors[N_VIEWERS] = {0};
    double wire_at[N_VIEWERS], wire_gap[N_VIEWERS] = {0}; /* datagrams on the wire (bytes out) */
    uint64_t wire[N_VIEWERS];
    double t_run0 = last_round, ended_at[N_VIEWERS]; /* when a viewer's state left JOINED */
    for (int i = 0; i < N_VIEWERS; i++)
        ended_at[i] = -1;
    for (int i = 0; i < N_VIEWERS; i++) {
        ack_at[i] = snap_at[i] = last_round;
        acks[i] = cl_client_stats(v[i])->acks_sent;
        wire[i] = cl_client_stats(v[i])->wire_bytes_out;
        wire_at[i] = last_round;
        snaps[i] = cl_client_stats(v[i])->snapshots;
    }
    np_proxy_reset_gaps(f->px); /* the gaps of the run, not of the joins */
    while (it_now() < deadline) {
        double t = it_now();
        longest_round = fmax(longest_round, t - last_round);
        last_round = t;
        cl_client_service(direct, 1);
        drain_events(direct, &ld);
        for (int i = 0; i < N_VIEWERS; i++) {
            service_errors[i] += cl_client_service(v[i], 1) < 0;
            drain_events(v[i], &lv[i]);
            const cl_stats *st = cl_client_stats(v[i]);
            double now = it_now();
            if (st->acks_sent != acks[i]) {
                acks[i] = st->acks_sent;
                ack_at[i] = now;
            }
            if (st->snapshots != snaps[i]) {
                snaps[i] = st->snapshots;
                snap_at[i] = now;
            }
            if (st->wire_bytes_out != wire[i]) {
                wire[i] = st->wire_bytes_out;
                wire_at[i] = now;
            }
            if (cl_client_state(v[i]) == CL_STATE_JOINED) {
                wire_gap[i] = fmax(wire_gap[i], now - wire_at[i]);
                ack_gap[i] = fmax(ack_gap[i], now - ack_at[i]);
                snap_gap[i] = fmax(snap_gap[i], now - snap_at[i]);
            } else if (ended_at[i] < 0) {
                ended_at[i] = now - t_run0;
            }
        }
        const proto_state *s = cl_client_latest(direct);
        if (s && !t0)
            t0 = s->tick;
        if (s && s->tick >= t0 + ticks_in(direct, run_s))
            break;
    }
    /* What is still on its way arrives: each viewer until it has the direct observer's last
     * event (ENet retries a reliable message at least once a second, so at 20 % loss each
     * way a few seconds; the deadline only guards against a hang). The direct observer is
     * serviced to keep its seat, but what it gets now is not counted: the run is over. */
    deadline = it_now() + WAIT_S;
    for (int behind = N_VIEWERS; behind > 0 && it_now() < deadline;) {
        cl_client_service(direct, 1);
        behind = 0;
        for (int i = 0; i < N_VIEWERS; i++) {
            cl_client_service(v[i], 1);
            drain_events(v[i], &lv[i]);
            if (cl_client_state(v[i]) == CL_STATE_JOINED && ld.n > 0 &&
                (lv[i].n == 0 || lv[i].seq[lv[i].n - 1] < ld.seq[ld.n - 1]))
                behind++;
        }
    }
    np_stats ps;
    np_proxy_get_stats(f->px, &ps);
    fprintf(stderr,
            "%.0f s of server time: direct %d events; proxy up %llu in %llu lost, down %llu in "
            "%llu lost; sends the kernel refused up %llu, down %llu, datagrams it dropped at the "
            "proxy's socket %lld; longest round of the clients' servicing %.0f ms, longest the "
            "proxy's thread was held up %.0f ms\n",
            run_s, ld.n, (unsigned long long)ps.up.dropped, (unsigned long long)ps.up.in,
            (unsigned long long)ps.down.dropped, (unsigned long long)ps.down.in,
            (unsigned long long)ps.up.send_failed, (unsigned long long)ps.down.send_failed,
            ps.listen_drops, 1000 * longest_round, ps.stall_max_ms);
    assert_int_gt(ld.n, 3);
    for (int i = 0; i < N_VIEWERS; i++) {
        const cl_stats *st = cl_client_stats(v[i]);
        /* What the proxy got from this viewer's socket (for a drop: did it still send?). */
        struct sockaddr_in me;
        socklen_t ml = sizeof me;
        uint16_t port = 0;
        uint64_t up_in = 0, up_out = 0;
        double up_gap = -1, out_gap = -1;
        if (getsockname(cl_client_socket(v[i]), (struct sockaddr *)&me, &ml) == 0)
            for (int c = 0; np_proxy_client_port(f->px, c, &port, &up_in, &up_gap, &up_out,
                                                 &out_gap) == 0;
                 c++)
                if (port == ntohs(me.sin_port))
                    break;
        if (port != ntohs(me.sin_port))
            up_in = up_out = 0, up_gap = out_gap = -1;
        fprintf(stderr,
                "lossy-%d: longest without a datagram on the wire %.0f ms; the proxy got %llu "
                "from it (longest between two in the run %.0f ms) and forwarded %llu (%.0f ms)\n",
                i, 1000 * wire_gap[i], (unsigned long long)up_in, up_gap,
                (unsigned long long)up_out, out_gap);
        fprintf(stderr,
                "lossy-%d: %d events, %d dup, %d out of order; snapshots %llu (longest without "
                "one %.0f ms), acks sent %llu (longest without one %.0f ms), rtt %u ms, %d "
                "failed services\n",
                i, lv[i].n, lv[i].dups, lv[i].out_of_order, (unsigned long long)st->snapshots,
                1000 * snap_gap[i], (unsigned long long)st->acks_sent, 1000 * ack_gap[i],
                (unsigned)st->rtt_ms, service_errors[i]);
        if (cl_client_state(v[i]) != CL_STATE_JOINED)
            fail_msg("lossy-%d dropped: %s (at %.3f s of the run; its last ACK at %.3f s, its "
                     "last snapshot at %.3f s; the proxy's thread was held up for up to %.0f "
                     "ms, and for that long the link was down, not lossy)",
                     i, cl_client_reason(v[i]), ended_at[i], ack_at[i] - t_run0,
                     snap_at[i] - t_run0, ps.stall_max_ms);
        assert_int_equal(lv[i].dups, 0);
        assert_int_equal(lv[i].out_of_order, 0);
        /* Every event the direct observer got after this viewer's first one, in order. */
        int k = 0;
        while (k < ld.n && ld.seq[k] < lv[i].seq[0])
            k++;
        for (int j = 0; j < lv[i].n && k + j < ld.n; j++) {
            assert_int_equal(lv[i].seq[j], ld.seq[k + j]);
            assert_int_equal(lv[i].type[j], ld.type[k + j]);
        }
        assert_int_ge(lv[i].n, ld.n - k);
    }
    it_kill(op);
    for (int i = 0; i < N_VIEWERS; i++)
        cl_client_destroy(v[i]);
    cl_client_destroy(direct);
}

/* A viewer connected to the server directly, once it has a state. */
static cl_client *direct_viewer_with_a_state(const fixture *f, const char *name)
{
    cl_client *cl = viewer(f, f->it.srv.port, name, 0);
    double deadline = it_now() + WAIT_S;
    while (!cl_client_latest(cl) && it_now() < deadline)
        cl_client_service(cl, 5);
    assert_non_null(cl_client_latest(cl));
    return cl;
}

/* ENet's retransmission at its worst: every reliable command (a ping, an event) is lost the
 * first HOLD times it is sent, each way, on a 200 ms round trip (ENet's first retransmit
 * timeout 500-600 ms here: sends at 0, about 0.6 and 1.6 s, then the 1 s cap). The link
 * survives only if both ends resend at least once a second and neither ENet gives up
 * before the command's send HOLD + 1, about 14 s after its first: a resend every 2 s (ENet
 * arming its next check from the doubled timeout, past the cap) reaches it after about
 * 24 s, past the client's 20 s; ENet's 10 s of before would end it too. Random loss makes
 * such runs far more rarely (0.36^14 at 20 % each way), but it makes them. */
#define HOLD 14
#define HOLD_RUN_S 23.0
static void a_message_lost_fourteen_times_in_a_row_keeps_the_link(void **state)
{
    fixture *f = *state;
    const np_impair slow = {.delay_ms = 100}, hold = {.delay_ms = 100, .hold_reliable = HOLD};
    np_proxy_set(f->px, &slow, &slow);
    cl_client *cl = viewer(f, np_proxy_port(f->px), "held", 0);
    double deadline = it_now() + WAIT_S;
    while (!cl_client_latest(cl) && it_now() < deadline)
        cl_client_service(cl, 5);
    assert_non_null(cl_client_latest(cl));
    np_proxy_set(f->px, &hold, &hold);
    /* Counted in the server's ticks as it runs; the deadline only guards a hang. */
    uint32_t t0 = cl_client_latest(cl)->tick;
    deadline = it_now() + HOLD_RUN_S * 3 + WAIT_S;
    while (cl_client_state(cl) == CL_STATE_JOINED && it_now() < deadline &&
           cl_client_latest(cl)->tick < t0 + ticks_in(cl, HOLD_RUN_S))
        cl_client_service(cl, 5);
    np_stats ps;
    np_proxy_get_stats(f->px, &ps);
    fprintf(stderr,
            "held link: %llu datagrams held up, %llu down; rtt %u ms; ended at tick %u of %u\n",
            (unsigned long long)ps.up.held, (unsigned long long)ps.down.held,
            (unsigned)cl_client_stats(cl)->rtt_ms,
            (unsigned)(cl_client_latest(cl)->tick - t0), (unsigned)ticks_in(cl, HOLD_RUN_S));
    if (cl_client_state(cl) != CL_STATE_JOINED)
        fail_msg("the held link was dropped: %s", cl_client_reason(cl));
    /* Both ends' commands were held their HOLD sends and more came after (pings once a
     * second): the run went past the first command's send HOLD + 1. */
    assert_int_gt(ps.up.held, HOLD);
    assert_int_gt(ps.down.held, HOLD);
    char *log = it_read_file(f->it.srv.err_path, NULL);
    assert_non_null(log);
    assert_not_contains(log, "nothing heard");
    free(log);
    cl_client_destroy(cl);
}

/* The machine holds everything up at once (seen for 2.6 s on a loaded 2-core machine): the
 * viewer stops being serviced (nothing more is sent), 0.5 s later, once the server has read
 * its last datagrams, the server is stopped for 3 s, and the viewer is serviced again
 * 0.3 s after the server woke. The server's silence clock (sv_net.c's awake clock) does not
 * count its own stall: the viewer keeps its seat, where a wall-clock count drops it at once
 * on waking (nothing heard for 3.5 s > 3 s). */
static void a_stall_of_the_whole_machine_drops_nobody(void **state)
{
    fixture *f = *state;
    cl_client *cl = direct_viewer_with_a_state(f, "stalled");
    it_sleep(0.5);
    assert_int_equal(kill(f->it.srv.pid, SIGSTOP), 0);
    it_sleep(3.0);
    assert_int_equal(kill(f->it.srv.pid, SIGCONT), 0);
    it_sleep(0.3); /* the server's ticks look at the silence before the viewer's next word */
    double until = it_now() + 2.0;
    while (it_now() < until)
        cl_client_service(cl, 5);
    char *log = it_read_file(f->it.srv.err_path, NULL);
    assert_non_null(log);
    if (strstr(log, "nothing heard"))
        fail_msg("the server dropped a peer after its own stall:\n%s", log);
    free(log);
    assert_int_equal(cl_client_state(cl), CL_STATE_JOINED);
    cl_client_destroy(cl);
}

/* A clock that can jump: the monotonic clock plus an offset. */
static double jumping_clock(void *user)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec + *(const double *)user;
}

/* The client's machine holds the client up for 8 s while the server is quiet (stopped, so
 * that nothing waits in the client's socket when it wakes): the client's clock jumps 8 s
 * between two looks. Its silence clock (cl_client.c's awake clock) counts the jump as
 * 0.25 s, so it does not say the server stopped answering (a wall-clock count says so at
 * once: 8 s > 5 s), and it keeps its seat once the server answers again. */
static void a_stall_of_the_client_is_not_the_servers_silence(void **state)
{
    fixture *f = *state;
    static double offset = 0;
    char err[256];
    cl_client *cl = NULL;
    cl_config cfg = {.host = "127.0.0.1",
                     .port = f->it.srv.port,
                     .code = it_server_code(&f->it.srv, "observer", NULL),
                     .name = "frozen",
                     .clock = jumping_clock,
                     .clock_user = &offset};
    assert_int_equal(cl_client_create(&cfg, &cl, err, sizeof err), 0);
    double deadline = it_now() + WAIT_S;
    while (!cl_client_latest(cl) && it_now() < deadline)
        cl_client_service(cl, 5);
    assert_non_null(cl_client_latest(cl));
    assert_int_equal(kill(f->it.srv.pid, SIGSTOP), 0);
    offset += 8.0;
    double until = it_now() + 1.0;
    while (it_now() < until)
        cl_client_service(cl, 5);
    assert_int_equal(kill(f->it.srv.pid, SIGCONT), 0);
    if (cl_client_state(cl) != CL_STATE_JOINED)
        fail_msg("the client blamed its own stall on the server: %s", cl_client_reason(cl));
    uint64_t snaps = cl_client_stats(cl)->snapshots;
    until = it_now() + 1.0;
    while (it_now() < until)
        cl_client_service(cl, 5);
    assert_int_equal(cl_client_state(cl), CL_STATE_JOINED);
    assert_int_gt(cl_client_stats(cl)->snapshots, snaps); /* the server answers again */
    cl_client_destroy(cl);
}

static void a_dead_server_is_reported_and_the_last_state_kept(void **state)
{
    fixture *f = *state;
    cl_client *cl = direct_viewer_with_a_state(f, "survivor");
    double deadline = it_now() + WAIT_S;
    it_kill(f->it.srv.pid);
    while (cl_client_state(cl) == CL_STATE_JOINED && it_now() < deadline)
        cl_client_service(cl, 5);
    assert_int_equal(cl_client_state(cl), CL_STATE_TIMED_OUT);
    assert_string_equal(cl_client_reason(cl), "the server stopped answering (no snapshot for 5 s)");
    assert_non_null(cl_client_latest(cl));
    proto_view v;
    double rt;
    assert_int_equal(cl_client_view(cl, &v, &rt), 0);
    cl_client_destroy(cl);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(a_late_welcome_does_not_set_the_view_behind, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(six_viewers_through_twenty_percent_loss_keep_their_seats,
                                        setup, teardown),
        cmocka_unit_test_setup_teardown(a_message_lost_fourteen_times_in_a_row_keeps_the_link,
                                        setup, teardown),
        cmocka_unit_test_setup_teardown(a_stall_of_the_whole_machine_drops_nobody, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(a_stall_of_the_client_is_not_the_servers_silence, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(a_dead_server_is_reported_and_the_last_state_kept, setup,
                                        teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
