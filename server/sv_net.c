/*
 * sv_net.c: the server's network and loop, the only file that includes libuv (ENet: also
 * sv_udp.c, its socket calls, and sv_pool.c, its allocator).
 *
 * One libuv loop drives everything:
 *  - a uv_poll on ENet's UDP socket: when it becomes readable, ENet is serviced with a zero
 *    timeout until it has no more events, and the poll then stops until the next tick. So
 *    the first datagram after a tick is handled at once (a handshake on an idle server),
 *    and under load the loop wakes at most twice per tick period instead of once per
 *    datagram: every wake costs an epoll_wait, a failing recvmsg and two scans of all of
 *    ENet's peers, which at hundreds of clients cost more than the datagrams themselves.
 *    Nothing waits longer for it: an operator's input only acts at the next tick anyway;
 *  - a one-shot uv_timer re-armed for the next tick: it first services ENet (what arrived
 *    since the poll stopped), then a fixed-step accumulator against uv_hrtime() runs
 *    sv_server_tick() once per due tick (catching up, within reason, after a stall), then
 *    ENet is flushed (the snapshots go out; ENet's retransmits and timeouts are driven
 *    from here too) and the poll restarts;
 *  - uv_signal handles for SIGINT and SIGTERM: the clients are told (events, reject), the
 *    loop runs at most one more second for the goodbyes to go out, then everything closes.
 * ENet's intercept hook charges every datagram to its source's token bucket before ENet
 * parses it (sv_limiter.c). ENet gives the hook no user pointer, so the hook finds this
 * struct from the event pointer it is handed: every enet_host_service() call here passes
 * &net->ev, a member of sv_net.
 */
#define _POSIX_C_SOURCE 200809L /* uv.h needs pthread_rwlock_t */

#include "server_local.h"

#include <enet/enet.h>
#include <enet/time.h> /* ENET_TIME_LESS */
#include <uv.h>

#include <inttypes.h>
#include <signal.h>
#include <sys/resource.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define SV_MAX_CATCHUP_TICKS 10
#define SV_SHUTDOWN_MS 1000
#define SV_UDP_BUFFER (4 << 20)      /* bytes of kernel buffer asked for, each way */
#define SV_PING_MS 1000              /* ENet keep-alive ping interval (ENet: 500) */
#define SV_PEER_TIMEOUT_MS 30000 /* ENet's maximum; see service() */
#define SV_HALF_OPEN_PER_ADDRESS 16  /* peers an IPv4 address may have half-open */
/* ENet doubles a reliable command's retransmit timeout at every loss without a bound, so on
 * a lossy link one message that is lost a few times in a row ends the connection (see
 * cap_retransmits()). No retransmit waits longer than this. */
#define SV_RTO_CAP_MS 1000
/* A connected peer from which nothing at all arrived for this long is gone ... */
#define SV_SILENT_MS 3000
/* ... counted on the awake clock (awake_ms()), on which one gap between two of the loop's
 * looks at the clock counts this much at most (or four tick periods, when longer). */
#define SV_AWAKE_STEP_MS 250

typedef struct {
    ENetEvent ev; /* first: see the file comment */
    sv_server *srv;
    ENetHost *host;
    uv_loop_t loop;
    uv_poll_t poll;
    uv_timer_t timer;
    uv_signal_t sigint, sigterm;
    int poll_started, poll_active, timer_started, sig_started;
    uint64_t period_ns, next_tick_ns;
    uint64_t overruns, ticks;
    int stopping;
    uint64_t stop_deadline_ms;
    uint64_t drops_logged;
    uint64_t next_report_ms;
    sv_limiter lim;
    sv_cookie_key cookie_key;
    /* The handshake before ENet (net_intercept): cookies sent, malformed cookie datagrams,
     * CONNECTs dropped (bad cookie or malformed), half-open peers replaced by a newer
     * attempt from the same port or refused for their address, connections refused by
     * --max-per-address. */
    uint64_t cookies_sent, cookie_bad, connect_dropped;
    uint64_t half_open_replaced, half_open_refused, per_address_refused;
    uint64_t connect_dropped_logged;
    uint64_t *heard_ms; /* per peer: when a datagram from it last arrived (awake clock) */
    uint64_t awake, awake_wall, awake_step; /* awake_ms(): the clock, its last look, its cap */
    uint64_t silent_dropped;
    /* Measurement only (--stats): nothing here changes what the loop does. */
    uint64_t start_ns, stats_period_ns, next_stats_ns;
    double time_scale; /* --time-scale: the server's clock runs this much faster */
    uint64_t late;                 /* ticks run more than one period after they were due */
    uint64_t late_max_ns;          /* the most a tick ran after it was due, since the last line */
    uint64_t work_ns, work_max_ns; /* time in sv_server_tick(): total, most since last line */
    /* Most since the last line: time in ENet's service (receiving and dispatching), in the
     * flush (ENet's and sv_udp's sends), and how late the tick's timer fired. */
    uint64_t service_max_ns, flush_max_ns, wake_max_ns;
    /* Most since the last line, over the timer's callbacks: wall time minus this thread's
     * CPU time, i.e. time the loop was not running although it had work (preempted, or its
     * virtual CPU descheduled; the loop never blocks inside a callback). */
    uint64_t offcpu_max_ns;
    uint32_t last_tot[4]; /* ENet's 32-bit totals when last read */
    uint64_t tot[4];      /* sent bytes, sent datagrams, received bytes, received datagrams */
} sv_net;

/* This thread's CPU time in ns (0 if the clock is missing). */
static uint64_t thread_cpu_ns(void)
{
    struct timespec ts;
    if (clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts) != 0)
        return 0;
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

static uint64_t now_ms(void)
{
    return uv_hrtime() / 1000000u;
}

/* The awake clock (ms) at wall time `wall` (ms): the wall clock, except that a gap between
 * two looks longer than net->awake_step counts as awake_step. The loop looks at least once
 * a tick (the timer) and at every datagram, so a longer gap is the server's own stall: its
 * machine did not run it (2.6 s seen on a loaded 2-core machine, every process held up at
 * once), and nobody could be heard meanwhile. A peer's silence is counted on this clock,
 * so the server's stall is not blamed on the peer whose last datagram came just before it. */
static uint64_t awake_ms(sv_net *net, uint64_t wall)
{
    if (wall > net->awake_wall) {
        uint64_t d = wall - net->awake_wall;
        net->awake += d < net->awake_step ? d : net->awake_step;
        net->awake_wall = wall;
    }
    return net->awake;
}

/* The server's clock (ms) at the wall time ns: the wall clock, or with --time-scale N a clock
 * that runs N times as fast from the start. Every time handed to sv_server_* is on it, so
 * ticks, the deadman and the keep-alives keep their meaning in session time; the flood
 * filter, ENet's timeouts and the shutdown deadline stay on the wall clock. */
static uint64_t server_ms(const sv_net *net, uint64_t ns)
{
    if (net->time_scale == 1.0 || ns < net->start_ns)
        return ns / 1000000u;
    return net->start_ns / 1000000u +
           (uint64_t)((double)(ns - net->start_ns) * net->time_scale / 1e6);
}

/* A CONNECT with a good cookie from `from`: 1 to let ENet have it. A source address and
 * port has at most one half-open peer (a new connect id from it replaces the old attempt,
 * as cl_net_restart() makes them; a retransmit of the same one passes, ENet ignores it),
 * and an IPv4 address at most SV_HALF_OPEN_PER_ADDRESS. Connected peers are counted
 * against --max-per-address when they connect (service()), not here. */
static int half_open_admit(sv_net *net, const ENetAddress *from, uint32_t connect_id)
{
    ENetHost *host = net->host;
    int same_address = 0;
    for (ENetPeer *p = host->peers; p < host->peers + host->peerCount; p++) {
        if (p->state != ENET_PEER_STATE_ACKNOWLEDGING_CONNECT || p->address.host != from->host)
            continue;
        if (p->address.port == from->port) {
            if (ENET_NET_TO_HOST_32(p->connectID) == connect_id)
                return 1;
            enet_peer_reset(p); /* no CONNECT event was ever reported for it */
            net->half_open_replaced++;
            continue;
        }
        same_address++;
    }
    if (same_address >= SV_HALF_OPEN_PER_ADDRESS) {
        net->half_open_refused++;
        return 0;
    }
    return 1;
}

/* Every datagram, before ENet parses it: the flood filter, then the cookie handshake
 * (docs/protocol.md §2.1). Returns 1 when the datagram was handled here (answered or
 * dropped), 0 to hand it to ENet. */
static int ENET_CALLBACK net_intercept(ENetHost *host, ENetEvent *event)
{
    if (!event)
        return 0;
    sv_net *net = (sv_net *)(void *)((char *)event - offsetof(sv_net, ev));
    const ENetAddress *from = &host->receivedAddress;
    uint64_t t = now_ms();
    uint64_t key = ((uint64_t)from->host << 16) | from->port;
    if (!sv_limiter_allow(&net->lim, key, t))
        return 1;
    const uint8_t *d = host->receivedData;
    size_t len = host->receivedDataLength;
    if (proto_is_cookie_datagram(d, len)) {
        if (proto_decode_cookie_request(d, len) != 0) {
            net->cookie_bad++;
            return 1;
        }
        uint8_t reply[PROTO_COOKIE_REPLY_LEN];
        uint32_t cookie = sv_cookie_make(&net->cookie_key, from->host, from->port, t);
        int n = proto_encode_cookie_reply(reply, sizeof reply, cookie);
        ENetBuffer b = {.data = reply, .dataLength = (size_t)n};
        if (n > 0 && enet_socket_send(host->socket, from, &b, 1) >= 0)
            net->cookies_sent++;
        return 1;
    }
    proto_enet_connect_info c;
    int rc = proto_enet_connect(d, len, &c);
    if (rc == 0) {
        /* To a peer: it is alive when it is that peer's address (ENet checks the rest). */
        unsigned id = ((unsigned)d[0] << 8 | d[1]) & 0x0fffu;
        if (id < host->peerCount && host->peers[id].address.host == from->host &&
            host->peers[id].address.port == from->port)
            net->heard_ms[id] = awake_ms(net, t);
        return 0;
    }
    if (rc < 0 || !sv_cookie_check(&net->cookie_key, from->host, from->port, c.data, t)) {
        net->connect_dropped++;
        return 1;
    }
    return half_open_admit(net, from, c.connect_id) ? 0 : 1;
}

/* Connected peers of the address of `peer`, itself not counted. */
static int connected_from(const sv_net *net, const ENetPeer *peer)
{
    int n = 0;
    for (const ENetPeer *p = net->host->peers; p < net->host->peers + net->host->peerCount; p++)
        if (p != peer && p->address.host == peer->address.host &&
            (p->state == ENET_PEER_STATE_CONNECTED ||
             p->state == ENET_PEER_STATE_DISCONNECT_LATER))
            n++;
    return n;
}

static int tr_send(void *ctx, int slot, int channel, const uint8_t *buf, size_t len)
{
    sv_net *net = ctx;
    ENetPeer *peer = &net->host->peers[slot];
    ENetPacket *p =
        enet_packet_create(buf, len, channel == PROTO_CH_CONTROL ? ENET_PACKET_FLAG_RELIABLE : 0);
    if (!p)
        return -1;
    if (enet_peer_send(peer, (enet_uint8)channel, p) < 0) {
        enet_packet_destroy(p); /* ENet owns the packet only when the send succeeded */
        return -1;
    }
    return 0;
}

static void tr_disconnect(void *ctx, int slot)
{
    sv_net *net = ctx;
    enet_peer_disconnect_later(&net->host->peers[slot], 0);
}

static uint32_t tr_rtt(void *ctx, int slot)
{
    sv_net *net = ctx;
    return net->host->peers[slot].roundTripTime;
}

/* Bounds the retransmit timeout of every reliable command in flight or waiting to be resent
 * at SV_RTO_CAP_MS. ENet 1.3 doubles it at every loss and drops the peer once it has grown
 * 32-fold (enet_peer_timeout's limit) and timeoutMinimum has passed without any
 * acknowledgement, or once timeoutMaximum has: at 20 % loss each way a message and its
 * acknowledgement fail together 36 % of the time, six times in a row for 0.2 % of the
 * messages, and a live viewer was dropped about every six minutes. Capped, a message is
 * retried at least once a second for as long as the link lives, and ENet drops a peer only
 * after timeoutMaximum without an acknowledgement of anything (service() sets the minimum
 * to the maximum). ENet's structures are public; this only lowers numbers ENet itself
 * would have reached later. */
static void cap_retransmits(ENetHost *host)
{
    for (ENetPeer *p = host->peers; p < host->peers + host->peerCount; p++) {
        if (p->state == ENET_PEER_STATE_DISCONNECTED || p->state == ENET_PEER_STATE_ZOMBIE)
            continue;
        ENetList *lists[2] = {&p->sentReliableCommands, &p->outgoingCommands};
        for (int k = 0; k < 2; k++)
            for (ENetListIterator it = enet_list_begin(lists[k]); it != enet_list_end(lists[k]);
                 it = enet_list_next(it)) {
                ENetOutgoingCommand *c = (ENetOutgoingCommand *)it;
                if (c->roundTripTimeout > SV_RTO_CAP_MS)
                    c->roundTripTimeout = SV_RTO_CAP_MS;
            }
        /* ENet arms the next retransmit check from the doubled timeout as it resends, before
         * this runs again; pulled in to the oldest command's capped timeout, as ENet computes
         * it, or a capped command is still resent only every 2 s. */
        if (!enet_list_empty(&p->sentReliableCommands)) {
            const ENetOutgoingCommand *oldest =
                (ENetOutgoingCommand *)enet_list_front(&p->sentReliableCommands);
            enet_uint32 due = oldest->sentTime + oldest->roundTripTimeout;
            if (ENET_TIME_LESS(due, p->nextTimeout))
                p->nextTimeout = due;
        }
    }
}

/* Drops the connected peers from which nothing arrived for SV_SILENT_MS of the awake clock
 * (a killed client, a pulled cable), as a disconnect. With cap_retransmits() ENet alone
 * would take timeoutMaximum (30 s) on a long link. */
static void drop_silent(sv_net *net, uint64_t wall)
{
    ENetHost *host = net->host;
    uint64_t t = awake_ms(net, wall);
    for (size_t i = 0; i < host->peerCount; i++) {
        ENetPeer *p = &host->peers[i];
        if (p->state != ENET_PEER_STATE_CONNECTED && p->state != ENET_PEER_STATE_DISCONNECT_LATER)
            continue;
        if (t < net->heard_ms[i] + SV_SILENT_MS)
            continue;
        /* ENet's own last-receive time says whether its datagrams stopped coming (both
         * old) or only this count missed them. */
        fprintf(stderr,
                "peer %zu: nothing heard for %d ms: dropped (ENet last took a datagram from it "
                "%u ms ago)\n",
                i, SV_SILENT_MS,
                (unsigned)(host->serviceTime - p->lastReceiveTime));
        net->silent_dropped++;
        sv_server_on_disconnect(net->srv, (int)i, t);
        enet_peer_reset(p);
    }
}

static void service(sv_net *net)
{
    cap_retransmits(net->host);
    int rounds = 0;
    for (;;) {
        int rc = enet_host_service(net->host, &net->ev, 0);
        if (rc < 0)
            break;
        /* ENet stops after 256 datagrams. When the batch (sv_udp.c) still holds some, one
         * more round reads them, since the poll cannot see them; more waits for the next
         * callback, so a flood cannot keep the loop from its ticks. */
        if (rc == 0 && (!sv_udp_pending() || rounds++ >= 1))
            break;
        if (rc == 0)
            continue;
        ENetPeer *peer = net->ev.peer;
        int slot = (int)(peer - net->host->peers);
        uint64_t t = server_ms(net, uv_hrtime());
        switch (net->ev.type) {
        case ENET_EVENT_TYPE_CONNECT: {
            net->heard_ms[slot] = awake_ms(net, now_ms());
            /* ENet's keep-alive ping, once a second rather than twice (each costs the
             * client an acknowledgement datagram); see client/cl_net.c. */
            enet_peer_ping_interval(peer, SV_PING_MS);
            /* ENet drops a peer once nothing it sent was acknowledged for its maximum, or
             * for its minimum once a command's retransmit timeout has grown to 32 times its
             * first value. cap_retransmits() keeps that under SV_RTO_CAP_MS, so the second
             * rule would act only on a short link (first timeout under 1000/32 ms), and
             * there it would end a lossy LAN link after 6 losses of one message in a row
             * (0.36^6 at 20 % loss each way: every few minutes). Both are the maximum:
             * drop_silent() takes a dead peer (a killed client) after SV_SILENT_MS. */
            enet_peer_timeout(peer, 32, SV_PEER_TIMEOUT_MS, SV_PEER_TIMEOUT_MS);
            /* No packet throttle. ENet's default drops unreliable packets at the sender
             * while the round-trip time varies: on a link with 20 % loss and 100 +- 30 ms
             * it discarded a third of a viewer's snapshots before they were sent, on top
             * of the link's own loss (counted from the snapshots' sequence numbers). Our
             * unreliable traffic is a few kB/s of state that is only useful fresh; there is
             * nothing to gain by thinning it. The command also reaches the client, whose
             * operator inputs are then not thinned either. */
            enet_peer_throttle_configure(peer, ENET_PEER_PACKET_THROTTLE_INTERVAL, 0, 0);
            char ip[64], addr[80];
            if (enet_address_get_host_ip(&peer->address, ip, sizeof ip) < 0)
                snprintf(ip, sizeof ip, "?");
            snprintf(addr, sizeof addr, "%s:%u", ip, (unsigned)peer->address.port);
            sv_server_on_connect(net->srv, slot, addr, t);
            if (peer->channelCount < PROTO_CH_COUNT) {
                /* Snapshots go on channel 1: a one-channel peer would sit there blind. */
                char text[64];
                snprintf(text, sizeof text, "connect with %d channels, not %u", PROTO_CH_COUNT,
                         (unsigned)peer->channelCount);
                sv_server_reject(net->srv, slot, REJECT_MALFORMED, text, 0);
            } else if (connected_from(net, peer) >= net->srv->cfg.max_per_address) {
                net->per_address_refused++;
                sv_server_reject(net->srv, slot, REJECT_SERVER_FULL,
                                 "too many connections from this address", 0);
            }
            break;
        }
        case ENET_EVENT_TYPE_RECEIVE:
            sv_server_on_receive(net->srv, slot, net->ev.channelID, net->ev.packet->data,
                                 net->ev.packet->dataLength, t);
            enet_packet_destroy(net->ev.packet);
            break;
        case ENET_EVENT_TYPE_DISCONNECT:
            sv_server_on_disconnect(net->srv, slot, t);
            break;
        default:
            break;
        }
    }
}

static void on_closed(uv_handle_t *h)
{
    (void)h;
}

static void close_all(sv_net *net)
{
    if (net->poll_started && !uv_is_closing((uv_handle_t *)&net->poll))
        uv_close((uv_handle_t *)&net->poll, on_closed);
    if (net->timer_started && !uv_is_closing((uv_handle_t *)&net->timer))
        uv_close((uv_handle_t *)&net->timer, on_closed);
    if (net->sig_started) {
        if (!uv_is_closing((uv_handle_t *)&net->sigint))
            uv_close((uv_handle_t *)&net->sigint, on_closed);
        if (!uv_is_closing((uv_handle_t *)&net->sigterm))
            uv_close((uv_handle_t *)&net->sigterm, on_closed);
    }
}

static void check_stop(sv_net *net)
{
    if (!net->stopping)
        return;
    if (sv_server_client_count(net->srv) == 0 || now_ms() >= net->stop_deadline_ms)
        close_all(net);
}

static void report(sv_net *net, uint64_t t)
{
    if (t < net->next_report_ms)
        return;
    net->next_report_ms = t + 10000;
    if (net->lim.dropped != net->drops_logged) {
        fprintf(stderr, "flood filter: %" PRIu64 " datagrams dropped (%" PRIu64 " passed)\n",
                net->lim.dropped, net->lim.passed);
        net->drops_logged = net->lim.dropped;
    }
    if (net->connect_dropped != net->connect_dropped_logged) {
        fprintf(stderr,
                "handshake: %" PRIu64 " connects without a good cookie dropped (%" PRIu64
                " cookies sent)\n",
                net->connect_dropped, net->cookies_sent);
        net->connect_dropped_logged = net->connect_dropped;
    }
    sv_limiter_join_report(net->srv->joins, t, stderr);
}

/* ENet's totals are 32-bit and wrap; they are folded into 64-bit sums at every tick. */
static void totals_update(sv_net *net)
{
    const uint32_t cur[4] = {net->host->totalSentData, net->host->totalSentPackets,
                             net->host->totalReceivedData, net->host->totalReceivedPackets};
    for (int k = 0; k < 4; k++) {
        net->tot[k] += (uint32_t)(cur[k] - net->last_tot[k]);
        net->last_tot[k] = cur[k];
    }
}

/* One "stats" line (docs/server.md, --stats): cumulative counters since the loop started,
 * so a reader takes the difference of two lines for a period. */
static void stats_print(sv_net *net, uint64_t now_ns)
{
    struct rusage ru;
    double cpu = 0;
    if (getrusage(RUSAGE_SELF, &ru) == 0)
        cpu = (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec +
              (double)ru.ru_stime.tv_sec + 1e-6 * (double)ru.ru_stime.tv_usec;
    totals_update(net);
    const sv_udp_stats_t *u = sv_udp_stats();
    fprintf(stderr,
            "stats t=%.3f ticks=%" PRIu64 " late=%" PRIu64 " skipped=%" PRIu64
            " late_max_ms=%.3f tick_ms_avg=%.4f tick_ms_max=%.3f cpu_s=%.3f sent_bytes=%" PRIu64
            " sent_packets=%" PRIu64 " recv_bytes=%" PRIu64 " recv_packets=%" PRIu64
            " sessions=%d clients=%d udp_sends=%" PRIu64 " udp_send_calls=%" PRIu64
            " udp_receives=%" PRIu64 " udp_receive_calls=%" PRIu64 " udp_drops=%lld"
            " service_ms_max=%.3f flush_ms_max=%.3f wake_ms_max=%.3f offcpu_ms_max=%.3f"
            " join_wrong=%" PRIu64 " join_refused=%" PRIu64 " join_bans=%" PRIu64
            " cookies_sent=%" PRIu64 " cookie_bad=%" PRIu64 " connect_dropped=%" PRIu64
            " half_open_replaced=%" PRIu64 " half_open_refused=%" PRIu64
            " per_address_refused=%" PRIu64 " silent_dropped=%" PRIu64 "\n",
            1e-9 * (double)(now_ns - net->start_ns), net->ticks, net->late, net->overruns,
            1e-6 * (double)net->late_max_ns,
            net->ticks ? 1e-6 * (double)net->work_ns / (double)net->ticks : 0.0,
            1e-6 * (double)net->work_max_ns, cpu, net->tot[0], net->tot[1], net->tot[2],
            net->tot[3], net->srv->n_sessions, sv_server_client_count(net->srv), u->sends,
            u->send_calls, u->receives, u->receive_calls, sv_udp_kernel_drops(net->host->socket),
            1e-6 * (double)net->service_max_ns, 1e-6 * (double)net->flush_max_ns,
            1e-6 * (double)net->wake_max_ns, 1e-6 * (double)net->offcpu_max_ns,
            net->srv->joins->wrong, net->srv->joins->refused, net->srv->joins->bans,
            net->cookies_sent, net->cookie_bad, net->connect_dropped, net->half_open_replaced,
            net->half_open_refused, net->per_address_refused, net->silent_dropped);
    net->late_max_ns = 0; /* the maxima are per line */
    net->work_max_ns = 0;
    net->service_max_ns = net->flush_max_ns = net->wake_max_ns = net->offcpu_max_ns = 0;
}

static void on_poll(uv_poll_t *h, int status, int events);

/* Restarts the poll that on_poll() stopped (see the file comment). */
static void poll_resume(sv_net *net)
{
    if (net->poll_active || !net->poll_started || uv_is_closing((uv_handle_t *)&net->poll))
        return;
    if (uv_poll_start(&net->poll, UV_READABLE, on_poll) == 0)
        net->poll_active = 1;
}

static void on_timer(uv_timer_t *h)
{
    sv_net *net = h->data;
    uint64_t woke = uv_hrtime(), cpu0 = thread_cpu_ns();
    if (woke > net->next_tick_ns && woke - net->next_tick_ns > net->wake_max_ns)
        net->wake_max_ns = woke - net->next_tick_ns;
    service(net); /* the inputs that arrived while the poll was stopped act in this tick */
    drop_silent(net, now_ms());
    uint64_t now = uv_hrtime();
    if (now - woke > net->service_max_ns)
        net->service_max_ns = now - woke;
    int n = 0;
    while (now >= net->next_tick_ns) {
        if (n == SV_MAX_CATCHUP_TICKS) {
            /* Too far behind (a stall): drop the ticks owed instead of spinning. */
            net->overruns++;
            fprintf(stderr, "tick overrun: %" PRIu64 " ms behind, skipping ahead\n",
                    (now - net->next_tick_ns) / 1000000u);
            net->next_tick_ns = now + net->period_ns;
            break;
        }
        uint64_t behind = now - net->next_tick_ns;
        if (behind > net->period_ns)
            net->late++;
        if (behind > net->late_max_ns)
            net->late_max_ns = behind;
        uint64_t w0 = uv_hrtime();
        sv_server_tick(net->srv, server_ms(net, now));
        uint64_t w = uv_hrtime() - w0;
        net->work_ns += w;
        if (w > net->work_max_ns)
            net->work_max_ns = w;
        net->ticks++;
        net->next_tick_ns += net->period_ns;
        n++;
    }
    uint64_t f0 = uv_hrtime();
    enet_host_flush(net->host);
    sv_udp_flush();
    uint64_t f = uv_hrtime() - f0;
    if (f > net->flush_max_ns)
        net->flush_max_ns = f;
    uint64_t wall = uv_hrtime() - woke, cpu = thread_cpu_ns() - cpu0;
    if (wall > cpu && wall - cpu > net->offcpu_max_ns)
        net->offcpu_max_ns = wall - cpu;
    poll_resume(net);
    totals_update(net);
    if (net->stats_period_ns && now >= net->next_stats_ns) {
        stats_print(net, now);
        net->next_stats_ns += net->stats_period_ns;
        if (net->next_stats_ns <= now)
            net->next_stats_ns = now + net->stats_period_ns;
    }
    report(net, now / 1000000u);
    check_stop(net);
    if (uv_is_closing((uv_handle_t *)h))
        return;
    uint64_t after = uv_hrtime();
    uint64_t wait_ms =
        net->next_tick_ns > after ? (net->next_tick_ns - after + 999999u) / 1000000u : 0;
    uv_timer_start(h, on_timer, wait_ms, 0);
}

static void on_poll(uv_poll_t *h, int status, int events)
{
    sv_net *net = h->data;
    (void)events;
    if (status < 0) {
        fprintf(stderr, "poll: %s\n", uv_strerror(status));
        return;
    }
    uint64_t t0 = uv_hrtime();
    service(net);
    enet_host_flush(net->host); /* replies (acknowledgements, a welcome) go out now */
    sv_udp_flush();
    uint64_t t = uv_hrtime() - t0;
    if (t > net->service_max_ns)
        net->service_max_ns = t;
    if (net->poll_active && uv_poll_stop(h) == 0)
        net->poll_active = 0;
    check_stop(net);
}

static void on_signal(uv_signal_t *h, int signum)
{
    sv_net *net = h->data;
    if (net->stopping) {
        fprintf(stderr, "signal %d again: stopping now\n", signum);
        net->stop_deadline_ms = 0;
        check_stop(net);
        return;
    }
    fprintf(stderr, "signal %d: shutting down\n", signum);
    net->stopping = 1;
    net->stop_deadline_ms = now_ms() + SV_SHUTDOWN_MS;
    sv_server_shutdown(net->srv);
    enet_host_flush(net->host);
    sv_udp_flush();
    check_stop(net);
}

/* Binds ENet's host on --bind/--port and sets it up for the server above it: packet sizes,
 * the intercept hook, batched UDP and the kernel's buffers. Fills *addr (what was asked
 * for). Returns SV_EXIT_OK, or the exit code after saying why on stderr. */
static int host_open(sv_net *net, const sv_config *cfg, ENetAddress *addr)
{
    memset(addr, 0, sizeof *addr);
    if (enet_address_set_host_ip(addr, cfg->bind) != 0 &&
        enet_address_set_host(addr, cfg->bind) != 0) {
        fprintf(stderr, "crane-server: --bind: cannot resolve '%s'\n", cfg->bind);
        return SV_EXIT_USAGE;
    }
    addr->port = (enet_uint16)cfg->port;
    net->host = enet_host_create(addr, (size_t)cfg->max_clients, PROTO_CH_COUNT, 0, 0);
    if (!net->host) {
        fprintf(stderr, "crane-server: cannot bind UDP %s:%d\n", cfg->bind, cfg->port);
        return SV_EXIT_RUNTIME;
    }
    /* ENet's own per-address limit counts half-open peers too; the cookie check and
     * half_open_admit() bound those, and service() counts connected ones. */
    net->host->duplicatePeers = ENET_PROTOCOL_MAXIMUM_PEER_ID;
    net->heard_ms = calloc(net->host->peerCount, sizeof *net->heard_ms);
    if (!net->heard_ms) {
        fprintf(stderr, "crane-server: out of memory\n");
        return SV_EXIT_RUNTIME;
    }
    /* A packet (either way) is at most the largest welcome; clients' messages are checked
     * against PROTO_MAX_CLIENT_MSG when they arrive. */
    size_t max_packet = net->srv->max_welcome > 8192 ? net->srv->max_welcome : 8192;
    /* Replays and branches are opened while running: their welcomes must fit too. */
    if (net->srv->catalog && max_packet < 64 * 1024)
        max_packet = 64 * 1024;
    net->host->maximumPacketSize = max_packet;
    net->srv->max_packet = max_packet;
    net->host->maximumWaitingData = SV_MAX_WAITING_DATA;
    net->host->intercept = net_intercept;
    sv_udp_attach(cfg->udp_batch ? net->host->socket : -1);
    /* The poll stops for the rest of a tick once it has woken (see the file comment), so a
     * tick's datagrams wait in the kernel: about 1 kB of buffer each, 600 per tick at 500
     * sessions. ENet asks for 256 kB. */
    int rcvbuf = sv_udp_set_buffers(net->host->socket, SV_UDP_BUFFER);
    if (rcvbuf < SV_UDP_BUFFER)
        fprintf(stderr,
                "crane-server: UDP receive buffer %d bytes (asked for %d; the kernel caps it at "
                "net.core.rmem_max): under heavy load datagrams may be dropped\n",
                rcvbuf, SV_UDP_BUFFER);
    return SV_EXIT_OK;
}

/* The loop's handles: the socket's poll, the tick timer (armed) and the two signals.
 * Returns SV_EXIT_OK, or SV_EXIT_RUNTIME after saying why, with the loop closed again. */
static int loop_open(sv_net *net, const sv_config *cfg)
{
    if (uv_loop_init(&net->loop) != 0) {
        fprintf(stderr, "crane-server: cannot create the event loop\n");
        return SV_EXIT_RUNTIME;
    }
    int rc = uv_poll_init(&net->loop, &net->poll, net->host->socket);
    if (rc == 0) {
        net->poll_started = 1;
        net->poll.data = net;
        rc = uv_poll_start(&net->poll, UV_READABLE, on_poll);
        net->poll_active = rc == 0;
    }
    if (rc == 0) {
        rc = uv_timer_init(&net->loop, &net->timer);
        net->timer_started = rc == 0;
        net->timer.data = net;
    }
    if (rc == 0) {
        uv_signal_init(&net->loop, &net->sigint);
        uv_signal_init(&net->loop, &net->sigterm);
        net->sig_started = 1;
        net->sigint.data = net;
        net->sigterm.data = net;
        rc = uv_signal_start(&net->sigint, on_signal, SIGINT);
        if (rc == 0)
            rc = uv_signal_start(&net->sigterm, on_signal, SIGTERM);
    }
    if (rc != 0) {
        fprintf(stderr, "crane-server: event loop setup: %s\n", uv_strerror(rc));
        close_all(net);
        uv_run(&net->loop, UV_RUN_DEFAULT);
        uv_loop_close(&net->loop);
        return SV_EXIT_RUNTIME;
    }
    net->period_ns = (uint64_t)(1e9 / ((double)net->srv->tick_hz * net->time_scale) + 0.5);
    net->start_ns = uv_hrtime();
    net->awake_wall = net->start_ns / 1000000u;
    net->awake_step = 4 * net->period_ns / 1000000u > SV_AWAKE_STEP_MS
                          ? 4 * net->period_ns / 1000000u
                          : SV_AWAKE_STEP_MS;
    net->next_tick_ns = net->start_ns + net->period_ns;
    net->stats_period_ns = (uint64_t)(cfg->stats_s * 1e9);
    net->next_stats_ns = net->start_ns + net->stats_period_ns;
    uv_timer_start(&net->timer, on_timer, net->period_ns / 1000000u, 0);
    return SV_EXIT_OK;
}

/* The lines a launcher waits for on stdout (docs/server.md): where it listens, the seats'
 * codes, "ready"; and, written before them, the server's rates on stderr, so that a
 * launcher that has read "ready" finds them there (test_server_handshake read the log
 * between the two and missed the line on a busy machine). */
static void announce(sv_net *net, const sv_config *cfg, const ENetAddress *addr, FILE *out)
{
    fprintf(stderr,
            "crane-server: %d session(s), tick %u Hz, snapshots %u Hz (operators %u Hz), "
            "max packet %zu bytes\n",
            net->srv->n_sessions, net->srv->tick_hz, net->srv->snapshot_hz, net->srv->operator_hz,
            net->host->maximumPacketSize);
    fflush(stderr);
    ENetAddress bound;
    if (enet_socket_get_address(net->host->socket, &bound) < 0)
        bound = *addr;
    char ip[64];
    if (enet_address_get_host_ip(addr, ip, sizeof ip) < 0)
        snprintf(ip, sizeof ip, "%s", cfg->bind);
    fprintf(out, "listening %s:%u\n", ip, (unsigned)bound.port);
    sv_server_print_seats(net->srv, out);
    fprintf(out, "ready\n");
    fflush(out);
}

/* The summary on stderr once the loop has stopped. */
static void summary(sv_net *net)
{
    if (net->stats_period_ns)
        stats_print(net, uv_hrtime());
    fprintf(stderr,
            "crane-server: stopped after %" PRIu64 " ticks, %" PRIu64 " overruns; flood filter "
            "dropped %" PRIu64 " of %" PRIu64 " datagrams; handshake: %" PRIu64
            " cookies sent, %" PRIu64 " connects dropped\n",
            net->ticks, net->overruns, net->lim.dropped, net->lim.dropped + net->lim.passed,
            net->cookies_sent, net->connect_dropped);
    const sv_udp_stats_t *u = sv_udp_stats();
    if (u->sends || u->receives)
        fprintf(stderr,
                "crane-server: UDP: %" PRIu64 " datagrams sent in %" PRIu64
                " sendmmsg calls (%" PRIu64 " refused), %" PRIu64 " received in %" PRIu64
                " recvmmsg calls (%" PRIu64 " too long)\n",
                u->sends, u->send_calls, u->send_errors, u->receives, u->receive_calls, u->skipped);
    else if (net->tot[1])
        fprintf(stderr, "crane-server: UDP: ENet's own socket calls were used (not batched)\n");
    long long drops = sv_udp_kernel_drops(net->host->socket);
    if (drops > 0)
        fprintf(stderr,
                "crane-server: UDP: the kernel dropped %lld datagrams (receive buffer full)\n",
                drops);
}

int sv_run(const sv_config *cfg, FILE *out)
{
    char err[1024];
    int exit_code = SV_EXIT_OK;
    if (sv_pool_enet_initialize() != 0) {
        fprintf(stderr, "crane-server: cannot initialise ENet\n");
        return SV_EXIT_RUNTIME;
    }
    sv_net *net = calloc(1, sizeof *net);
    if (!net) {
        enet_deinitialize();
        return SV_EXIT_RUNTIME;
    }
    sv_transport tr = {.ctx = net, .send = tr_send, .disconnect = tr_disconnect, .rtt_ms = tr_rtt};
    net->srv = sv_server_create(cfg, &tr, err, sizeof err, &exit_code);
    if (!net->srv) {
        fprintf(stderr, "crane-server: %s\n", err);
        free(net);
        enet_deinitialize();
        return exit_code;
    }
    /* Clients of a faster session send faster (an operator one input per tick). */
    net->time_scale = cfg->time_scale > 0 ? cfg->time_scale : 1.0;
    double rate = cfg->rate_limit * (net->time_scale > 1 ? net->time_scale : 1);
    sv_limiter_init(&net->lim, rate, 2.0 * rate);
    ENetAddress addr;
    if (sv_cookie_init(&net->cookie_key) != 0) {
        fprintf(stderr, "crane-server: no random numbers for the handshake key\n");
        exit_code = SV_EXIT_RUNTIME;
    } else if ((exit_code = host_open(net, cfg, &addr)) == SV_EXIT_OK) {
        net->srv->out = out;
        if ((exit_code = loop_open(net, cfg)) == SV_EXIT_OK) {
            announce(net, cfg, &addr, out);
            uv_run(&net->loop, UV_RUN_DEFAULT);
            uv_loop_close(&net->loop);
            summary(net);
        }
    }
    if (net->host) {
        sv_udp_detach();
        enet_host_destroy(net->host);
    }
    sv_server_destroy(net->srv);
    free(net->heard_ms);
    free(net);
    enet_deinitialize();
    sv_pool_release();
    return exit_code;
}
