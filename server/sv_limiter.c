/*
 * sv_limiter.c: the flood filter behind the ENet intercept. Every datagram that reaches the
 * server's socket is charged to its source (IPv4 address and port) before ENet parses it;
 * a source over its rate is dropped unseen, so a flood costs the server one table lookup
 * per datagram. The table is fixed (SV_LIMITER_SLOTS buckets, SV_LIMITER_WAYS-way set
 * associative): looking up, refilling and replacing never allocate. The caller passes the
 * time in; nothing here reads a clock.
 */
#include "server_local.h"

#include <string.h>

void sv_limiter_init(sv_limiter *l, double rate, double burst)
{
    memset(l, 0, sizeof *l);
    l->rate = rate > 0 ? rate : 0;
    l->burst = burst >= 1 ? burst : 1;
}

/* 64-bit mix (splitmix64's finaliser) so neighbouring ports spread over the sets. */
static uint64_t mix(uint64_t x)
{
    x ^= x >> 30;
    x *= 0xbf58476d1ce4e5b9ull;
    x ^= x >> 27;
    x *= 0x94d049bb133111ebull;
    x ^= x >> 31;
    return x;
}

int sv_limiter_allow(sv_limiter *l, uint64_t key, uint64_t now_ms)
{
    if (l->rate <= 0) {
        l->passed++;
        return 1;
    }
    size_t set = (size_t)(mix(key) % (SV_LIMITER_SLOTS / SV_LIMITER_WAYS)) * SV_LIMITER_WAYS;
    sv_bucket *b = NULL, *victim = &l->b[set];
    for (size_t i = set; i < set + SV_LIMITER_WAYS; i++) {
        sv_bucket *c = &l->b[i];
        if (c->used && c->key == key) {
            b = c;
            break;
        }
        /* Replace an unused bucket first, else the least recently used one. */
        if (victim->used && (!c->used || c->last_ms < victim->last_ms))
            victim = c;
    }
    if (!b) {
        b = victim;
        b->used = 1;
        b->key = key;
        b->tokens = l->burst;
        b->last_ms = now_ms;
    }
    if (now_ms > b->last_ms) {
        b->tokens += l->rate * (double)(now_ms - b->last_ms) / 1000.0;
        if (b->tokens > l->burst)
            b->tokens = l->burst;
        b->last_ms = now_ms;
    }
    if (b->tokens >= 1.0) {
        b->tokens -= 1.0;
        l->passed++;
        return 1;
    }
    l->dropped++;
    return 0;
}
