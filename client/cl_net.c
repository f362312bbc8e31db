/*
 * cl_net.c: the client's ENet connection, and the only file of client/ that includes ENet.
 * One host with one outgoing peer and PROTO_CH_COUNT channels; events are handed out one
 * at a time and the packet of the previous one is freed on the next poll.
 *
 * Before ENet connects, the cookie handshake (docs/protocol.md §2.1): a COOKIE REQUEST goes
 * from the host's own socket to the server every CL_COOKIE_RETRY_MS until a COOKIE REPLY
 * comes back, read straight from the socket (ENet has no peer yet, so nothing else is
 * expected there); its cookie is the data of enet_host_connect(). The server drops any
 * connect without a good one.
 */
#include "cl_local.h"

#include <enet/enet.h>
#include <enet/time.h> /* ENET_TIME_LESS */

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CL_PING_MS 1000       /* ENet keep-alive ping interval (ENet: 500) */
#define CL_COOKIE_RETRY_MS 200 /* a cookie request unanswered this long is sent again */
#define CL_RTO_CAP_MS 1000     /* no reliable retransmit waits longer (see rto_cap()) */
/* ENet drops the link when nothing it sent was acknowledged for this long. With a retransmit
 * at least every CL_RTO_CAP_MS that is 20 tries of one command: at 20 % loss each way all of
 * them fail with odds of 0.36^20, about once in 2 * 10^9 commands (a client sends about one
 * a second). The core's snapshot timeout notices a dead server sooner once joined. */
#define CL_ENET_TIMEOUT_MS 20000

struct cl_net {
    ENetHost *host;
    ENetPeer *peer; /* NULL while the cookie is asked for */
    ENetAddress addr;
    ENetPacket *held; /* packet of the last CL_NET_RECEIVED event */
    int connected;
    int asked;                  /* a cookie request has been sent */
    uint64_t cookie_datagrams;  /* datagrams from the server read in the cookie phase */
    enet_uint32 cookie_sent_at; /* enet_time_get() of the last request */
};

static void peer_setup(ENetPeer *peer)
{
    /* The handshake and snapshot timeouts are the core's; ENet's own should not fire first
     * on a lossy link. Its minimum is its maximum: the minimum ends a link after 6 losses of
     * one message in a row on a short link, where the 32-fold growth of the retransmit
     * timeout stays under the cap (rto_cap()). */
    enet_peer_timeout(peer, 32, CL_ENET_TIMEOUT_MS, CL_ENET_TIMEOUT_MS);
    /* ENet pings when no reliable data went out for this long; every ping and its
     * acknowledgement is a datagram of its own (44 bytes on the wire), and snapshots and
     * acks keep the link busy anyway: once a second instead of ENet's twice. */
    enet_peer_ping_interval(peer, CL_PING_MS);
}

/* ENet doubles a reliable command's retransmit timeout at every loss, without a bound, and
 * gives up on the peer once it has grown 32-fold: on a link that loses one datagram in five
 * each way that ends a connection every few minutes (docs/client.md, "Lossy links"). The
 * server caps it the same way (server/sv_net.c); here for the one peer, before each
 * service, so a lost hello, acknowledgement or fragment of the welcome is retried at least
 * once a second and only the core's own timeouts (and ENet's CL_ENET_TIMEOUT_MS without any
 * acknowledgement) end the connection.
 *
 * Capping the commands is not enough by itself: ENet arms the peer's next retransmit check
 * (nextTimeout) from the doubled timeout as it resends, before this runs again, so a capped
 * command was still resent only every 2 s, and in ENet's 10 s a command lost seven times in
 * a row (0.36^7 at 20 % loss each way: about once per 20 client-minutes) ended the link.
 * The check is pulled in to the oldest command's capped timeout, as ENet itself computes it
 * (protocol.c: the front of sentReliableCommands, sentTime + roundTripTimeout). */
static void rto_cap(ENetPeer *peer)
{
    ENetList *in_flight = &peer->sentReliableCommands, *queued = &peer->outgoingCommands;
    for (ENetListIterator it = enet_list_begin(in_flight); it != enet_list_end(in_flight);
         it = enet_list_next(it))
        if (((ENetOutgoingCommand *)it)->roundTripTimeout > CL_RTO_CAP_MS)
            ((ENetOutgoingCommand *)it)->roundTripTimeout = CL_RTO_CAP_MS;
    for (ENetListIterator it = enet_list_begin(queued); it != enet_list_end(queued);
         it = enet_list_next(it))
        if (((ENetOutgoingCommand *)it)->roundTripTimeout > CL_RTO_CAP_MS)
            ((ENetOutgoingCommand *)it)->roundTripTimeout = CL_RTO_CAP_MS;
    if (!enet_list_empty(in_flight)) {
        const ENetOutgoingCommand *oldest = (ENetOutgoingCommand *)enet_list_front(in_flight);
        enet_uint32 due = oldest->sentTime + oldest->roundTripTimeout;
        if (ENET_TIME_LESS(due, peer->nextTimeout))
            peer->nextTimeout = due;
    }
}

static void cookie_ask(cl_net *n)
{
    uint8_t req[PROTO_COOKIE_REQUEST_LEN];
    int len = proto_encode_cookie_request(req, sizeof req);
    ENetBuffer b = {.data = req, .dataLength = (size_t)len};
    enet_socket_send(n->host->socket, &n->addr, &b, 1); /* a loss is retried */
    n->asked = 1;
    n->cookie_sent_at = enet_time_get();
}

/* The cookie phase of cl_net_poll(): asks again when due, waits at most timeout_ms for a
 * reply, and starts ENet's connect with its cookie. Returns 0 or CL_ENET. */
static int cookie_poll(cl_net *n, int timeout_ms)
{
    enet_uint32 since = enet_time_get() - n->cookie_sent_at;
    if (!n->asked || since >= CL_COOKIE_RETRY_MS) {
        cookie_ask(n);
        since = 0;
    }
    enet_uint32 wait = CL_COOKIE_RETRY_MS - since;
    if (timeout_ms >= 0 && (enet_uint32)timeout_ms < wait)
        wait = (enet_uint32)timeout_ms;
    enet_uint32 cond = ENET_SOCKET_WAIT_RECEIVE;
    if (enet_socket_wait(n->host->socket, &cond, wait) < 0)
        return CL_ENET;
    for (int i = 0; i < 16 && (cond & ENET_SOCKET_WAIT_RECEIVE); i++) {
        uint8_t buf[64];
        ENetAddress from;
        ENetBuffer b = {.data = buf, .dataLength = sizeof buf};
        int r = enet_socket_receive(n->host->socket, &from, &b, 1);
        if (r <= 0)
            break;
        uint32_t cookie;
        if (from.host != n->addr.host || from.port != n->addr.port)
            continue; /* not from the server: dropped */
        n->cookie_datagrams++;
        if (proto_decode_cookie_reply(buf, (size_t)r, &cookie) != 0)
            continue; /* a late answer to an earlier attempt */
        n->peer = enet_host_connect(n->host, &n->addr, PROTO_CH_COUNT, cookie);
        if (!n->peer)
            return CL_ENET;
        peer_setup(n->peer);
        enet_host_flush(n->host); /* the connect goes out now, not at the next poll */
        break;
    }
    return 0;
}

int cl_net_open(cl_net **out, const char *host, uint16_t port, char *err, size_t errlen)
{
    *out = NULL;
    if (enet_initialize() != 0) {
        snprintf(err, errlen, "ENet initialisation failed");
        return CL_ENET;
    }
    cl_net *n = calloc(1, sizeof *n);
    if (!n) {
        enet_deinitialize();
        snprintf(err, errlen, "out of memory");
        return CL_ENOMEM;
    }
    ENetAddress addr = {.port = port};
    if (enet_address_set_host(&addr, host) != 0) {
        snprintf(err, errlen, "cannot resolve host '%s'", host);
        free(n);
        enet_deinitialize();
        return CL_ERESOLVE;
    }
    n->host = enet_host_create(NULL, 1, PROTO_CH_COUNT, 0, 0);
    if (!n->host) {
        snprintf(err, errlen, "cannot create an ENet host (UDP socket)");
        free(n);
        enet_deinitialize();
        return CL_ENET;
    }
    n->addr = addr;
    cookie_ask(n);
    *out = n;
    return 0;
}

int cl_net_restart(cl_net *n)
{
    if (n->connected)
        return 0;
    /* A fresh connect (new cookie, new connect id) instead of ENet's doubling retransmit
     * timeout; the server replaces the half-open peer of the old attempt from this port. */
    if (n->peer)
        enet_peer_reset(n->peer);
    n->peer = NULL;
    cookie_ask(n);
    return 0;
}

void cl_net_close(cl_net *n)
{
    if (!n)
        return;
    if (n->held)
        enet_packet_destroy(n->held);
    if (n->peer && n->connected) {
        enet_peer_disconnect_now(n->peer, 0);
        enet_host_flush(n->host);
    }
    enet_host_destroy(n->host);
    free(n);
    enet_deinitialize();
}

int cl_net_poll(cl_net *n, int timeout_ms, cl_net_event *ev)
{
    memset(ev, 0, sizeof *ev);
    if (n->held) {
        enet_packet_destroy(n->held);
        n->held = NULL;
    }
    if (!n->peer)
        return cookie_poll(n, timeout_ms < 0 ? 0 : timeout_ms);
    rto_cap(n->peer);
    ENetEvent e;
    int r = enet_host_service(n->host, &e, timeout_ms < 0 ? 0u : (enet_uint32)timeout_ms);
    if (r < 0)
        return CL_ENET;
    if (r == 0)
        return 0;
    switch (e.type) {
    case ENET_EVENT_TYPE_CONNECT:
        n->connected = 1;
        ev->kind = CL_NET_CONNECTED;
        return 1;
    case ENET_EVENT_TYPE_DISCONNECT:
        n->connected = 0;
        ev->kind = CL_NET_DISCONNECTED;
        return 1;
    case ENET_EVENT_TYPE_RECEIVE:
        n->held = e.packet;
        ev->kind = CL_NET_RECEIVED;
        ev->channel = e.channelID;
        ev->data = e.packet->data;
        ev->len = e.packet->dataLength;
        return 1;
    case ENET_EVENT_TYPE_NONE:
        break;
    }
    return 0;
}

int cl_net_send(cl_net *n, int channel, const void *data, size_t len, int reliable)
{
    if (!n->connected)
        return CL_ESTATE;
    if (channel < 0 || channel >= PROTO_CH_COUNT)
        return CL_EINVAL;
    ENetPacket *p = enet_packet_create(data, len, reliable ? ENET_PACKET_FLAG_RELIABLE : 0);
    if (!p)
        return CL_ENOMEM;
    /* ENet owns the packet only when the send succeeded. */
    if (enet_peer_send(n->peer, (enet_uint8)channel, p) != 0) {
        enet_packet_destroy(p);
        return CL_ESEND;
    }
    return 0;
}

void cl_net_flush(cl_net *n)
{
    enet_host_flush(n->host);
}

void cl_net_disconnect(cl_net *n)
{
    if (n->connected)
        enet_peer_disconnect(n->peer, 0);
}

int cl_net_socket(const cl_net *n)
{
    return n->host ? (int)n->host->socket : -1;
}

int cl_net_connected(const cl_net *n)
{
    return n->connected;
}

uint32_t cl_net_rtt_ms(const cl_net *n)
{
    return n->peer ? n->peer->roundTripTime : 0;
}

void cl_net_totals(const cl_net *n, uint64_t *bytes_in, uint64_t *bytes_out)
{
    *bytes_in = n->host->totalReceivedData;
    *bytes_out = n->host->totalSentData;
}

uint64_t cl_net_heard(const cl_net *n)
{
    return n->cookie_datagrams + n->host->totalReceivedPackets;
}
