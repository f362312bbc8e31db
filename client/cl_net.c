/*
 * cl_net.c: the client's ENet connection, and the only file of client/ that includes ENet.
 * One host with one outgoing peer and PROTO_CH_COUNT channels; events are handed out one
 * at a time and the packet of the previous one is freed on the next poll.
 */
#include "cl_local.h"

#include <enet/enet.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CL_PING_MS 1000 /* ENet keep-alive ping interval (ENet: 500) */

struct cl_net {
    ENetHost *host;
    ENetPeer *peer;
    ENetAddress addr;
    ENetPacket *held; /* packet of the last CL_NET_RECEIVED event */
    int connected;
};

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
    n->peer = enet_host_connect(n->host, &addr, PROTO_CH_COUNT, 0);
    if (!n->peer) {
        snprintf(err, errlen, "cannot start an ENet connection to %s:%u", host, (unsigned)port);
        enet_host_destroy(n->host);
        free(n);
        enet_deinitialize();
        return CL_ENET;
    }
    /* The handshake and snapshot timeouts are the core's; ENet's own should not fire first
     * on a lossy link, nor linger for half a minute on a dead one. */
    enet_peer_timeout(n->peer, 32, 5000, 10000);
    /* ENet pings when no reliable data went out for this long; every ping and its
     * acknowledgement is a datagram of its own (44 bytes on the wire), and snapshots and
     * acks keep the link busy anyway: once a second instead of ENet's twice. */
    enet_peer_ping_interval(n->peer, CL_PING_MS);
    *out = n;
    return 0;
}

int cl_net_restart(cl_net *n)
{
    if (n->connected)
        return 0;
    /* A fresh connect (new connect id) instead of ENet's doubling retransmit timeout; the
     * server drops the half-open peer of the old attempt on its own. */
    enet_peer_reset(n->peer);
    n->peer = enet_host_connect(n->host, &n->addr, PROTO_CH_COUNT, 0);
    if (!n->peer)
        return CL_ENET;
    enet_peer_timeout(n->peer, 32, 5000, 10000);
    enet_peer_ping_interval(n->peer, CL_PING_MS);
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
