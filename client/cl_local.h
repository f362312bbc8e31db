/*
 * cl_local.h: internals shared by the files of client/. No other folder includes it.
 *
 * cl_net.c is the only file that sees ENet; the rest of the core talks to it through the
 * small cl_net_* interface below (connect, poll one event, send, disconnect).
 */
#ifndef CRANE_CL_LOCAL_H
#define CRANE_CL_LOCAL_H

#include "client.h"

#include <stddef.h>
#include <stdint.h>

typedef struct cl_net cl_net;

typedef enum {
    CL_NET_NONE = 0,
    CL_NET_CONNECTED = 1,
    CL_NET_RECEIVED = 2,
    CL_NET_DISCONNECTED = 3,
} cl_net_event_kind;

typedef struct {
    cl_net_event_kind kind;
    int channel;
    const uint8_t *data; /* CL_NET_RECEIVED: valid until the next cl_net_poll() */
    size_t len;
} cl_net_event;

/* Resolves host and starts an ENet connection with PROTO_CH_COUNT channels. On success
 * *out owns the connection (cl_net_close()). Fills err on failure. */
int cl_net_open(cl_net **out, const char *host, uint16_t port, char *err, size_t errlen);
/* While not connected: abandons the connect attempt and starts a new one. */
int cl_net_restart(cl_net *n);
/* Disconnects politely (flushed, not waited for) and frees. Accepts NULL. */
void cl_net_close(cl_net *n);
/* Waits up to timeout_ms for one event; returns 1 with *ev filled, 0 when none, or a
 * negative CL_E* code. Frees the previous event's packet. */
int cl_net_poll(cl_net *n, int timeout_ms, cl_net_event *ev);
/* Queues bytes on a channel (copied). CL_ESTATE when not connected. */
int cl_net_send(cl_net *n, int channel, const void *data, size_t len, int reliable);
/* Sends what is queued now. */
void cl_net_flush(cl_net *n);
/* Asks the peer to disconnect (the CL_NET_DISCONNECTED event follows). */
void cl_net_disconnect(cl_net *n);
int cl_net_connected(const cl_net *n);
int cl_net_socket(const cl_net *n); /* the UDP socket's descriptor, -1 if none */
uint32_t cl_net_rtt_ms(const cl_net *n);
/* Datagrams received from the server so far (cookie replies and ENet's): any change means
 * the server answers. */
uint64_t cl_net_heard(const cl_net *n);
void cl_net_totals(const cl_net *n, uint64_t *bytes_in, uint64_t *bytes_out);

/* Event queue with sequence tracking (cl_events.c). */
#define CL_EVENT_QUEUE 256

typedef struct {
    msg_event q[CL_EVENT_QUEUE];
    int head, count;
    uint32_t last_seq; /* 0: none yet */
} cl_eventq;

void cl_eventq_init(cl_eventq *q);
/* Returns 1 when queued, 0 when a duplicate (seq not above the last), 2 when queued after a
 * gap, -1 when the queue was full (the oldest is dropped to make room; still queued). */
int cl_eventq_push(cl_eventq *q, const msg_event *e);
int cl_eventq_pop(cl_eventq *q, msg_event *out);

#endif
