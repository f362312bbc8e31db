/*
 * sv_cookie.c: the cookies of the handshake before ENet's connect (docs/protocol.md §2.1).
 * A cookie is the first 32 bits of SipHash-2-4 (libsodium's crypto_shorthash) under a key
 * drawn at start-up, of the client's IPv4 address, UDP port and the current time window.
 * It proves the client receives datagrams at that address and port, without the server
 * keeping anything per client: a spoofed source never sees its cookie. The caller passes
 * the time in; nothing here reads a clock.
 */
#include "server_local.h"

#include <sodium.h>

#include <string.h>

int sv_cookie_init(sv_cookie_key *k)
{
    if (sodium_init() < 0)
        return SV_ERANDOM;
    crypto_shorthash_keygen(k->key);
    return 0;
}

uint32_t sv_cookie_at(const sv_cookie_key *k, uint32_t ip, uint16_t port, uint64_t window)
{
    /* The address and port as they are on the wire, then the window little-endian. */
    uint8_t in[14], out[crypto_shorthash_BYTES];
    memcpy(in, &ip, 4);
    in[4] = (uint8_t)(port >> 8);
    in[5] = (uint8_t)port;
    for (int i = 0; i < 8; i++)
        in[6 + i] = (uint8_t)(window >> (8 * i));
    crypto_shorthash(out, in, sizeof in, k->key);
    return (uint32_t)out[0] | (uint32_t)out[1] << 8 | (uint32_t)out[2] << 16 |
           (uint32_t)out[3] << 24;
}

uint32_t sv_cookie_make(const sv_cookie_key *k, uint32_t ip, uint16_t port, uint64_t now_ms)
{
    return sv_cookie_at(k, ip, port, now_ms / SV_COOKIE_WINDOW_MS);
}

int sv_cookie_check(const sv_cookie_key *k, uint32_t ip, uint16_t port, uint32_t cookie,
                    uint64_t now_ms)
{
    uint64_t w = now_ms / SV_COOKIE_WINDOW_MS;
    if (cookie == sv_cookie_at(k, ip, port, w))
        return 1;
    return w > 0 && cookie == sv_cookie_at(k, ip, port, w - 1);
}
