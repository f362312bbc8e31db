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

/* ------------------------------------------------------------------------------------------
 * The failed-join limiter. Wrong codes are charged to the source's IPv4 address (not its
 * port: a new port is free to an attacker) and to the whole server. The arithmetic of what
 * this leaves a guesser is in docs/server.md, "Join codes".
 */
void sv_limiter_join_init(sv_join_limiter *l)
{
    memset(l, 0, sizeof *l);
    l->tokens = SV_JOIN_SERVER_BURST;
}

static void join_refill(sv_join_limiter *l, uint64_t now_ms)
{
    if (now_ms > l->last_ms) {
        l->tokens += SV_JOIN_SERVER_RATE * (double)(now_ms - l->last_ms) / 1000.0;
        if (l->tokens > SV_JOIN_SERVER_BURST)
            l->tokens = SV_JOIN_SERVER_BURST;
    }
    if (now_ms > l->last_ms || l->last_ms == 0)
        l->last_ms = now_ms;
}

/* The record of ip; with create, a new one in place of the least recently used of its set. */
static sv_join_record *join_find(sv_join_limiter *l, uint32_t ip, uint64_t now_ms, int create)
{
    size_t set = (size_t)(mix(ip) % (SV_JOIN_SLOTS / SV_JOIN_WAYS)) * SV_JOIN_WAYS;
    sv_join_record *victim = &l->r[set];
    for (size_t i = set; i < set + SV_JOIN_WAYS; i++) {
        sv_join_record *c = &l->r[i];
        if (c->fails && c->ip == ip) {
            /* Forgotten an hour after the last wrong code, unless still banned. */
            if (now_ms >= c->last_ms + SV_JOIN_FORGET_MS && now_ms >= c->until_ms) {
                c->fails = 0;
                victim = c;
                break;
            }
            return c;
        }
        if (victim->fails && (!c->fails || c->last_ms < victim->last_ms))
            victim = c;
    }
    if (!create)
        return NULL;
    memset(victim, 0, sizeof *victim);
    victim->ip = ip;
    return victim;
}

int sv_limiter_join_check(sv_join_limiter *l, uint32_t ip, uint64_t now_ms, uint64_t *wait_ms)
{
    join_refill(l, now_ms);
    *wait_ms = 0;
    sv_join_record *r = join_find(l, ip, now_ms, 0);
    if (!r)
        return SV_JOIN_OK; /* a clean address is always heard: the crew gets in */
    if (now_ms < r->until_ms) {
        *wait_ms = r->until_ms - now_ms;
        l->refused++;
        return r->fails >= SV_JOIN_BAN_AFTER ? SV_JOIN_BANNED : SV_JOIN_BACKOFF;
    }
    if (l->tokens < 1.0) {
        /* The server's budget of wrong codes is spent: addresses that have guessed wrong
         * before wait until it refills. */
        *wait_ms = (uint64_t)((1.0 - l->tokens) / SV_JOIN_SERVER_RATE * 1000.0) + 1;
        l->refused++;
        return SV_JOIN_SERVER_BUSY;
    }
    return SV_JOIN_OK;
}

uint64_t sv_limiter_join_wrong(sv_join_limiter *l, uint32_t ip, uint64_t now_ms)
{
    join_refill(l, now_ms);
    l->wrong++;
    l->tokens = l->tokens >= 1.0 ? l->tokens - 1.0 : 0.0;
    sv_join_record *r = join_find(l, ip, now_ms, 1);
    r->fails++;
    r->last_ms = now_ms;
    uint64_t wait = 0;
    if (r->fails >= SV_JOIN_BAN_AFTER) {
        wait = SV_JOIN_BAN_MS;
        if (r->fails == SV_JOIN_BAN_AFTER)
            l->bans++;
    } else if (r->fails > SV_JOIN_FREE) {
        wait = (uint64_t)SV_JOIN_BACKOFF_MS << (r->fails - SV_JOIN_FREE - 1);
    }
    r->until_ms = now_ms + wait;
    return wait;
}

void sv_limiter_join_report(sv_join_limiter *l, uint64_t now_ms, FILE *log)
{
    if (now_ms < l->next_log_ms)
        return;
    l->next_log_ms = now_ms + SV_JOIN_LOG_MS;
    if (l->wrong == l->logged_wrong && l->refused == l->logged_refused)
        return;
    if (log)
        fprintf(log,
                "join limiter: %llu wrong codes, %llu joins refused unheard in the last %d s "
                "(%llu, %llu, %llu addresses banned since the start)\n",
                (unsigned long long)(l->wrong - l->logged_wrong),
                (unsigned long long)(l->refused - l->logged_refused), SV_JOIN_LOG_MS / 1000,
                (unsigned long long)l->wrong, (unsigned long long)l->refused,
                (unsigned long long)l->bans);
    l->logged_wrong = l->wrong;
    l->logged_refused = l->refused;
}
