/*
 * cl_events.c: the queue of session events between the network and the application, and
 * the per-session sequence check. ENet's reliable channel already delivers in order and
 * once per connection; the check catches what it cannot: a server that repeats events
 * after a reconnect, or skips some.
 */
#include "cl_local.h"

#include <string.h>

void cl_eventq_init(cl_eventq *q)
{
    memset(q, 0, sizeof *q);
}

int cl_eventq_push(cl_eventq *q, const msg_event *e)
{
    int r = 1;
    if (q->last_seq != 0) {
        if (e->seq <= q->last_seq)
            return 0;
        if (e->seq != q->last_seq + 1)
            r = 2;
    }
    q->last_seq = e->seq;
    if (q->count == CL_EVENT_QUEUE) {
        /* The application stopped reading; keep the newest. */
        q->head = (q->head + 1) % CL_EVENT_QUEUE;
        q->count--;
        r = -1;
    }
    q->q[(q->head + q->count) % CL_EVENT_QUEUE] = *e;
    q->count++;
    return r;
}

int cl_eventq_pop(cl_eventq *q, msg_event *out)
{
    if (q->count == 0)
        return 0;
    *out = q->q[q->head];
    q->head = (q->head + 1) % CL_EVENT_QUEUE;
    q->count--;
    return 1;
}
