/*
 * sv_pool.c: ENet's allocator in crane-server. At load the server creates and frees about
 * 4,500 small blocks a tick (for every snapshot sent and every input received, ENet
 * allocates a packet, its data and a command), in bursts larger than glibc's per-thread
 * cache holds, so most of them took malloc's slow path (_int_malloc: 4 % of the server's
 * CPU at 500 sessions). Here blocks of six size classes (64 B to 2 KiB) are kept on free
 * lists and reused; larger ones (the peer table) come from malloc. Each block carries its
 * class in a 16-byte header, so alignment stays malloc's. A class keeps at most
 * SV_POOL_KEEP_BYTES of free blocks; beyond that they go back to malloc.
 *
 * Contract: single-threaded. crane-server calls ENet from its loop's thread only, and the
 * allocator is installed by sv_run() for that process alone. Under AddressSanitizer ENet
 * keeps malloc, so that the sanitizer still sees every use after free of its blocks (the
 * unit tests still exercise the free lists there).
 */
#include "server_local.h"

#include <enet/enet.h>
#include <stdlib.h>

#if defined(__SANITIZE_ADDRESS__)
#define SV_POOL_OFF 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SV_POOL_OFF 1
#endif
#endif

#define SV_POOL_CLASSES 6
#define SV_POOL_MIN 64
#define SV_POOL_HEADER 16
#define SV_POOL_BIG 0xffu
#define SV_POOL_KEEP_BYTES (8u << 20)

typedef union pool_block {
    union pool_block *next; /* while free */
    unsigned char header[SV_POOL_HEADER];
} pool_block;

static struct {
    pool_block *free[SV_POOL_CLASSES];
    size_t n_free[SV_POOL_CLASSES];
} pool;

static size_t class_size(unsigned c)
{
    return (size_t)SV_POOL_MIN << c;
}

void *ENET_CALLBACK sv_pool_malloc(size_t size)
{
    unsigned c = 0;
    while (c < SV_POOL_CLASSES && class_size(c) < size)
        c++;
    pool_block *b;
    if (c < SV_POOL_CLASSES && pool.free[c]) {
        b = pool.free[c];
        pool.free[c] = b->next;
        pool.n_free[c]--;
    } else {
        size_t want = c < SV_POOL_CLASSES ? class_size(c) : size;
        b = malloc(SV_POOL_HEADER + want);
        if (!b)
            return NULL;
    }
    b->header[0] = c < SV_POOL_CLASSES ? (unsigned char)c : SV_POOL_BIG;
    return b->header + SV_POOL_HEADER;
}

void ENET_CALLBACK sv_pool_free(void *p)
{
    if (!p)
        return;
    pool_block *b = (pool_block *)((unsigned char *)p - SV_POOL_HEADER);
    unsigned c = b->header[0];
    if (c >= SV_POOL_CLASSES || pool.n_free[c] * class_size(c) >= SV_POOL_KEEP_BYTES) {
        free(b);
        return;
    }
    b->next = pool.free[c];
    pool.free[c] = b;
    pool.n_free[c]++;
}

int sv_pool_enet_initialize(void)
{
#ifdef SV_POOL_OFF
    return enet_initialize();
#else
    ENetCallbacks cb = {.malloc = sv_pool_malloc, .free = sv_pool_free, .no_memory = NULL};
    return enet_initialize_with_callbacks(ENET_VERSION, &cb);
#endif
}

size_t sv_pool_kept_bytes(void)
{
    size_t n = 0;
    for (unsigned c = 0; c < SV_POOL_CLASSES; c++)
        n += pool.n_free[c] * class_size(c);
    return n;
}

void sv_pool_release(void)
{
    for (unsigned c = 0; c < SV_POOL_CLASSES; c++) {
        while (pool.free[c]) {
            pool_block *b = pool.free[c];
            pool.free[c] = b->next;
            free(b);
        }
        pool.n_free[c] = 0;
    }
}
