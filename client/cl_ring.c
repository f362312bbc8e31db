/*
 * cl_ring.c: the last CL_RING_CAP decoded snapshot states, by tick. The server encodes each
 * snapshot against the newest tick the client acknowledged; the client looks that tick up
 * here. Ticks need not be consecutive (snapshots are lost, or sent every few ticks), so
 * the ring is filled in arrival order and searched, 64 compares per snapshot.
 */
#include "client.h"

#include <string.h>

void cl_ring_clear(cl_ring *r)
{
    memset(r->used, 0, sizeof r->used);
    r->next = 0;
}

void cl_ring_put(cl_ring *r, const proto_state *st)
{
    for (int i = 0; i < CL_RING_CAP; i++)
        if (r->used[i] && r->st[i].tick == st->tick) {
            r->st[i] = *st;
            return;
        }
    r->st[r->next] = *st;
    r->used[r->next] = 1;
    r->next = (r->next + 1) % CL_RING_CAP;
}

const proto_state *cl_ring_find(const cl_ring *r, uint32_t tick)
{
    for (int i = 0; i < CL_RING_CAP; i++)
        if (r->used[i] && r->st[i].tick == tick)
            return &r->st[i];
    return NULL;
}
