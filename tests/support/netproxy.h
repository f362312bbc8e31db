/*
 * netproxy.h: a loopback UDP impairment proxy for the integration tests (the kernel here
 * has no netem). It listens on one UDP port and forwards every client's datagrams to one
 * server address through a socket of its own per client (like a NAT), so the server sees
 * one peer per client, and sends the server's answers back. Each direction drops,
 * delays (mean +- uniform jitter), duplicates and reorders datagrams with its own settings,
 * drawn from a seeded PRNG, and the settings can change while it runs.
 *
 * The proxy runs on a thread of its own. Every function here may be called from any thread;
 * np_proxy_stop() must be the last call on a proxy.
 */
#ifndef CRANE_NETPROXY_H
#define CRANE_NETPROXY_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Impairment of one direction; all zero forwards at once and unchanged. */
typedef struct {
    double loss_pct;    /* datagrams dropped, % */
    double delay_ms;    /* mean one-way delay added */
    double jitter_ms;   /* delay varies uniformly in [delay - jitter, delay + jitter] */
    double dup_pct;     /* datagrams sent twice (each copy with its own delay), % */
    double reorder_pct; /* datagrams held back 10..50 ms more, so later ones overtake, % */
} np_impair;

typedef struct {
    uint64_t in, out; /* datagrams received, datagrams sent (copies included) */
    uint64_t dropped, duplicated, reordered;
    uint64_t overflow; /* dropped because the delay queue was full */
    uint64_t bytes_in;
} np_dir_stats;

typedef struct {
    np_dir_stats up;   /* client -> server */
    np_dir_stats down; /* server -> client */
    int clients;
} np_stats;

typedef struct {
    uint16_t listen_port; /* 0: an ephemeral port (np_proxy_port()) */
    const char *to_host;  /* IPv4 address of the server, numeric ("127.0.0.1") */
    uint16_t to_port;
    np_impair up, down;
    uint64_t seed; /* PRNG seed; 0 means 1 */
} np_config;

typedef struct np_proxy np_proxy;

/* Binds 127.0.0.1:listen_port and starts the proxy thread. On success *out owns the proxy
 * (np_proxy_stop()); on failure returns -1 and writes a message into err. */
int np_proxy_start(const np_config *cfg, np_proxy **out, char *err, size_t errlen);
/* The port the proxy listens on. */
uint16_t np_proxy_port(const np_proxy *p);
/* Changes the impairment at once (NULL keeps a direction as it is). Datagrams already
 * queued keep their release times. */
void np_proxy_set(np_proxy *p, const np_impair *up, const np_impair *down);
void np_proxy_get_stats(np_proxy *p, np_stats *out);
/* Stops the thread, drops what is queued, closes the sockets and frees. Accepts NULL. */
void np_proxy_stop(np_proxy *p);

/* Parses "loss=20,delay=100,jitter=30,dup=2,reorder=5" (any subset, any order) into *out
 * (fields not named are left as they are). Returns 0, or -1 on a bad spec. */
int np_impair_parse(const char *spec, np_impair *out);

#ifdef __cplusplus
}
#endif
#endif
