/*
 * netproxy.h: a loopback UDP impairment proxy for the integration tests (the kernel here
 * has no netem). It listens on one UDP port and forwards every client's datagrams to one
 * server address through a socket of its own per client (like a NAT), so the server sees
 * one peer per client, and sends the server's answers back. Each direction drops,
 * delays (mean +- uniform jitter), duplicates and reorders datagrams with its own settings,
 * drawn from a seeded PRNG, and the settings can change while it runs.
 *
 * What it decided can be read back, so that a test checks the decisions rather than timing
 * the link: counters and a summary of the scheduled delays per direction (np_stats), and,
 * when asked for (np_config.log_cap), a record per datagram of its draws and the delay
 * scheduled for each copy (np_proxy_get_log()). Both directions draw from the one seeded
 * PRNG, so the decisions depend only on the order the datagrams arrive in, not on when.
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
    /* Each reliable ENet command (one that asks for an acknowledgement: a reliable message,
     * a ping, a disconnect; told apart by channel, sequence number and command) is lost the
     * first hold_reliable times it is sent: every datagram that carries one of those sends
     * is dropped, before the loss draw. A deterministic worst case of retransmission: the
     * command gets through on send hold_reliable + 1, and a link survives it only if the
     * sender retries often enough before its timeout. 0: off. */
    int hold_reliable;
} np_impair;

typedef struct {
    uint64_t in, out;    /* datagrams received, datagrams sent (copies included) */
    uint64_t dropped;    /* by the loss draw */
    uint64_t held;       /* by hold_reliable (not counted in dropped) */
    uint64_t duplicated; /* datagrams that drew a second copy */
    uint64_t reordered;  /* copies that drew the extra 10..50 ms hold */
    uint64_t overflow;   /* copies dropped because the delay queue was full */
    uint64_t send_failed; /* copies whose send() failed (the kernel refused them) */
    uint64_t bytes_in;
    /* Copies put in the delay queue, and the delays scheduled for them (jitter and reorder
     * hold included; min and max are 0 while scheduled is 0). */
    uint64_t scheduled;
    double delay_sum_ms, delay_min_ms, delay_max_ms;
} np_dir_stats;

typedef struct {
    np_dir_stats up;   /* client -> server */
    np_dir_stats down; /* server -> client */
    int clients;
    /* Datagrams the kernel dropped at the proxy's listening socket (its buffer full: they
     * never reached the proxy, so no impairment decided them); -1 unknown. */
    long long listen_drops;
    /* The longest time (ms) between two turns of the proxy's loop, which turns at least
     * every 20 ms when it can run: longer means its thread was held up (a loaded machine
     * not running it), and for that long the link was down, not impaired. */
    double stall_max_ms;
} np_stats;

typedef struct {
    uint16_t listen_port; /* 0: an ephemeral port (np_proxy_port()) */
    const char *to_host;  /* IPv4 address of the server, numeric ("127.0.0.1") */
    uint16_t to_port;
    np_impair up, down;
    uint64_t seed;  /* PRNG seed; 0 means 1 */
    size_t log_cap; /* datagrams per direction whose decisions are kept (the first ones); 0: none */
} np_config;

typedef enum { NP_UP, NP_DOWN } np_dir;

#define NP_UNSENT UINT64_MAX

/* What the proxy decided for one received datagram (np_proxy_get_log()). Copy c of it was
 * due at at_ms + delay_ms[c], exactly (the queue compares these same doubles); copies go out
 * in the order of their due times, ties in the order they were queued. */
typedef struct {
    double at_ms;          /* when the proxy read it, ms since np_proxy_start() */
    uint32_t len;          /* bytes */
    uint8_t dropped;       /* lost by the loss draw */
    uint8_t copies;        /* copies scheduled: 0 when dropped, 2 when duplicated */
    uint8_t reordered[2];  /* copy c drew the reorder hold */
    double delay_ms[2];    /* delay scheduled for copy c (>= 0) */
    double sent_ms[2];     /* when copy c was sent, ms since start; -1 until then (or never) */
    uint64_t sent_rank[2]; /* copy c was the direction's sent_rank-th datagram out, from 0;
                            * NP_UNSENT until sent (or when the queue was full) */
} np_decision;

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
/* The i-th client the proxy has seen (in the order their first datagrams came): its source
 * port, the datagrams it sent the proxy and the longest time between two of them (ms), the
 * copies forwarded to the server and the longest time between two of those. 0, or -1 when
 * there is no such client. */
int np_proxy_client_port(np_proxy *p, int i, uint16_t *port, uint64_t *up_in, double *up_gap_ms,
                         uint64_t *up_out, double *out_gap_ms);
/* Starts the longest-gap measures of every client seen so far, and stall_max_ms, again from
 * now on. */
void np_proxy_reset_gaps(np_proxy *p);
/* Copies the decisions about datagrams first .. first + max - 1 of direction dir (numbered
 * from 0 in the order the proxy read them; only the first cfg->log_cap are kept) into out.
 * Returns how many it copied: fewer than max when fewer have been read or kept. A copy not
 * yet sent shows sent_rank NP_UNSENT; read again once np_stats.out says it has gone. */
size_t np_proxy_get_log(np_proxy *p, np_dir dir, size_t first, np_decision *out, size_t max);
/* Stops the thread, drops what is queued, closes the sockets and frees. Accepts NULL. */
void np_proxy_stop(np_proxy *p);

/* Parses "loss=20,delay=100,jitter=30,dup=2,reorder=5,hold=12" (any subset, any order) into *out
 * (fields not named are left as they are). Returns 0, or -1 on a bad spec. */
int np_impair_parse(const char *spec, np_impair *out);

#ifdef __cplusplus
}
#endif
#endif
