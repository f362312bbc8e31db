/*
 * netproxy.c: the loopback UDP impairment proxy (netproxy.h).
 *
 * One thread polls the listening socket and one upstream socket per client. A datagram
 * that survives the loss draw is put in a delay queue with its release time (now + delay
 * +- jitter, plus 10..50 ms when drawn for reordering; a duplicate gets a second entry with
 * its own delay); the thread sends whatever is due and sleeps until the next release or a
 * new datagram. The queue is a fixed pool allocated at start, scanned for the earliest
 * release (ties in arrival order): a few hundred entries at most on a test's link.
 *
 * Times are ms since np_proxy_start(), so that a logged decision holds the very doubles the
 * queue compared (np_decision: due = at_ms + delay_ms) and a test can rebuild the order of
 * release from the log alone.
 */
#define _POSIX_C_SOURCE 200809L /* clock_gettime, poll */
#define _DEFAULT_SOURCE         /* SO_MEMINFO */

#include "netproxy.h"

#include <arpa/inet.h>
#include <errno.h>
#include <linux/sock_diag.h> /* SK_MEMINFO_* */
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

/* One direction's decision log; the first cap datagrams are kept. */
typedef struct {
    np_decision *rec;
    size_t cap;
} np_log;

#define NP_MAX_CLIENTS 32
#define NP_QUEUE 4096
#define NP_MAX_DGRAM 2048

typedef struct {
    int used;
    double due;
    uint64_t order;
    int fd; /* socket to send from */
    struct sockaddr_in to;
    size_t len;
    uint8_t *data;    /* NP_MAX_DGRAM bytes in the pool */
    np_decision *rec; /* its datagram's log record, or NULL when not kept */
    int copy;         /* which copy of it this is (0 or 1) */
} np_entry;

/* Sends seen of each reliable ENet command, per direction (np_impair.hold_reliable): an
 * open-addressing table of keys channel << 24 | command << 16 | sequence number, cleared
 * when it fills (a test's link has a few reliable commands in flight at a time). */
#define NP_HOLD_SLOTS 4096
typedef struct {
    uint32_t key[NP_HOLD_SLOTS];
    uint16_t sends[NP_HOLD_SLOTS]; /* 0: slot unused */
    int used;
} np_holds;

typedef struct {
    struct sockaddr_in addr; /* the client as the proxy sees it */
    int fd;                  /* upstream socket, connected to the server */
    uint64_t up_in;          /* datagrams it sent the proxy (under the lock) */
    double up_last_ms, up_gap_ms; /* the last one's time, the longest time between two */
    uint64_t up_out;              /* of them, copies forwarded to the server */
    double out_last_ms, out_gap_ms; /* as up_last_ms and up_gap_ms, for those */
} np_client;

struct np_proxy {
    int listen_fd;
    uint16_t port;
    struct sockaddr_in server;
    pthread_t thread;
    atomic_int stop;

    pthread_mutex_t lock; /* settings, stats and the logs */
    np_impair up, down;
    np_stats stats;
    np_log log_up, log_down;
    np_holds holds_up, holds_down;
    double t0; /* CLOCK_MONOTONIC ms at start: the zero of every time here */

    uint64_t rng;
    uint64_t order;
    np_client clients[NP_MAX_CLIENTS];
    int n_clients;
    np_entry *q;
    uint8_t *pool;
    int q_used;
};

static double mono_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e3 + (double)ts.tv_nsec * 1e-6;
}

/* ms since start; non-decreasing, as the queue's order needs. */
static double now_ms(const np_proxy *p)
{
    return mono_ms() - p->t0;
}

/* splitmix64: small, seedable, good enough for loss draws. */
static uint64_t rng_next(uint64_t *s)
{
    uint64_t z = (*s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

/* Uniform in [0, 1). */
static double rng_unit(uint64_t *s)
{
    return (double)(rng_next(s) >> 11) * (1.0 / 9007199254740992.0);
}

/* Queues one copy and notes its delay; called with the lock held. */
static void enqueue(np_proxy *p, int fd, const struct sockaddr_in *to, const uint8_t *data,
                    size_t len, double now, double delay, np_dir_stats *st, np_decision *rec,
                    int copy)
{
    if (p->q_used == NP_QUEUE || len > NP_MAX_DGRAM) {
        st->overflow++;
        return;
    }
    for (int i = 0; i < NP_QUEUE; i++) {
        np_entry *e = &p->q[i];
        if (e->used)
            continue;
        e->used = 1;
        e->due = now + delay;
        e->order = p->order++;
        e->fd = fd;
        e->to = *to;
        e->len = len;
        e->rec = rec;
        e->copy = copy;
        memcpy(e->data, data, len);
        p->q_used++;
        break;
    }
    if (st->scheduled == 0 || delay < st->delay_min_ms)
        st->delay_min_ms = delay;
    if (st->scheduled == 0 || delay > st->delay_max_ms)
        st->delay_max_ms = delay;
    st->delay_sum_ms += delay;
    st->scheduled++;
}

/* ENet's framing (ENet 1.3 protocol.h, which both ends here speak): a 2-byte peer field
 * whose top bit says a 2-byte sent time follows, then commands, each a 4-byte header
 * (command number in the low 4 bits of byte 0, 0x80 = wants an acknowledgement; channel;
 * big-endian reliable sequence number) and a fixed body, some with a payload whose length
 * is a big-endian 16-bit field. Returns the fixed size of command number n and the offset
 * of its payload length (0: none), or 0 for a number ENet does not have. */
static size_t enet_command_size(unsigned n, size_t *len_at)
{
    static const unsigned char size[13] = {0, 8, 48, 44, 8, 4, 6, 8, 24, 8, 12, 16, 24};
    static const unsigned char len_off[13] = {0, 0, 0, 0, 0, 0, 4, 6, 6, 6, 0, 0, 6};
    if (n == 0 || n > 12)
        return 0;
    *len_at = len_off[n];
    return size[n];
}

/* 1 when the datagram carries a send of a reliable command that hold_reliable still holds
 * (and counts those sends); 0 otherwise, or when it cannot be parsed (compressed, cut).
 * Called with the lock held. */
static int held_reliable(np_holds *h, int hold, const uint8_t *d, size_t len)
{
    if (len < 2 || (d[0] & 0x40)) /* compressed: neither end here compresses */
        return 0;
    size_t at = (d[0] & 0x80) ? 4 : 2, n_keys = 0;
    uint32_t keys[64];
    while (at + 4 <= len && n_keys < 64) {
        size_t len_at = 0, size = enet_command_size(d[at] & 0x0fu, &len_at);
        if (size == 0 || at + size > len)
            return 0;
        size_t payload = len_at ? (size_t)d[at + len_at] << 8 | d[at + len_at + 1] : 0;
        if (d[at] & 0x80)
            keys[n_keys++] = (uint32_t)d[at + 1] << 24 | (uint32_t)(d[at] & 0x0fu) << 16 |
                             (uint32_t)d[at + 2] << 8 | d[at + 3];
        at += size + payload;
    }
    int held = 0;
    for (size_t k = 0; k < n_keys; k++) {
        if (h->used > NP_HOLD_SLOTS / 2)
            memset(h, 0, sizeof *h);
        size_t i = (keys[k] * 2654435761u) % NP_HOLD_SLOTS;
        while (h->sends[i] && h->key[i] != keys[k])
            i = (i + 1) % NP_HOLD_SLOTS;
        if (!h->sends[i]) {
            h->key[i] = keys[k];
            h->used++;
        }
        if (h->sends[i] < UINT16_MAX)
            h->sends[i]++;
        held |= h->sends[i] <= hold;
    }
    return held;
}

/* Applies one direction's impairment to a received datagram. */
static void impair(np_proxy *p, int dir_up, int fd, const struct sockaddr_in *to,
                   const uint8_t *data, size_t len)
{
    pthread_mutex_lock(&p->lock);
    np_impair im = dir_up ? p->up : p->down;
    np_dir_stats *st = dir_up ? &p->stats.up : &p->stats.down;
    np_log *log = dir_up ? &p->log_up : &p->log_down;
    np_decision *rec = st->in < log->cap ? &log->rec[st->in] : NULL;
    st->in++;
    st->bytes_in += len;
    double now = now_ms(p);
    if (rec)
        *rec = (np_decision){.at_ms = now,
                             .len = (uint32_t)len,
                             .sent_ms = {-1, -1},
                             .sent_rank = {NP_UNSENT, NP_UNSENT}};
    if (im.hold_reliable > 0 &&
        held_reliable(dir_up ? &p->holds_up : &p->holds_down, im.hold_reliable, data, len)) {
        st->held++;
        if (rec)
            rec->dropped = 1;
        pthread_mutex_unlock(&p->lock);
        return;
    }
    if (rng_unit(&p->rng) * 100.0 < im.loss_pct) {
        st->dropped++;
        if (rec)
            rec->dropped = 1;
        pthread_mutex_unlock(&p->lock);
        return;
    }
    int copies = rng_unit(&p->rng) * 100.0 < im.dup_pct ? 2 : 1;
    if (copies == 2)
        st->duplicated++;
    if (rec)
        rec->copies = (uint8_t)copies;
    for (int c = 0; c < copies; c++) {
        double d = im.delay_ms + im.jitter_ms * (2.0 * rng_unit(&p->rng) - 1.0);
        if (rng_unit(&p->rng) * 100.0 < im.reorder_pct) {
            d += 10.0 + 40.0 * rng_unit(&p->rng);
            st->reordered++;
            if (rec)
                rec->reordered[c] = 1;
        }
        if (d < 0)
            d = 0;
        if (rec)
            rec->delay_ms[c] = d;
        enqueue(p, fd, to, data, len, now, d, st, rec, c);
    }
    pthread_mutex_unlock(&p->lock);
}

/* Sends everything due; returns the ms until the next release (or -1 when empty). */
static double flush_due(np_proxy *p)
{
    for (;;) {
        double now = now_ms(p);
        int best = -1;
        for (int i = 0; i < NP_QUEUE && p->q_used; i++) {
            np_entry *e = &p->q[i];
            if (e->used && (best < 0 || e->due < p->q[best].due ||
                            (e->due == p->q[best].due && e->order < p->q[best].order)))
                best = i;
        }
        if (best < 0)
            return -1;
        np_entry *e = &p->q[best];
        if (e->due > now)
            return e->due - now;
        ssize_t r = e->fd == p->listen_fd ? sendto(e->fd, e->data, e->len, 0,
                                                   (const struct sockaddr *)&e->to, sizeof e->to)
                                          : send(e->fd, e->data, e->len, 0);
        pthread_mutex_lock(&p->lock);
        np_dir_stats *st = e->fd == p->listen_fd ? &p->stats.down : &p->stats.up;
        if (r < 0)
            st->send_failed++;
        for (int k = 0; r >= 0 && e->fd != p->listen_fd && k < p->n_clients; k++) {
            np_client *cl = &p->clients[k];
            if (cl->fd != e->fd)
                continue;
            if (cl->up_out > 0 && now - cl->out_last_ms > cl->out_gap_ms)
                cl->out_gap_ms = now - cl->out_last_ms;
            cl->out_last_ms = now;
            cl->up_out++;
        }
        if (r >= 0) {
            if (e->rec) {
                e->rec->sent_ms[e->copy] = now;
                e->rec->sent_rank[e->copy] = st->out;
            }
            st->out++;
        }
        pthread_mutex_unlock(&p->lock);
        e->used = 0;
        p->q_used--;
    }
}

static np_client *client_for(np_proxy *p, const struct sockaddr_in *from)
{
    for (int i = 0; i < p->n_clients; i++)
        if (p->clients[i].addr.sin_port == from->sin_port &&
            p->clients[i].addr.sin_addr.s_addr == from->sin_addr.s_addr)
            return &p->clients[i];
    if (p->n_clients == NP_MAX_CLIENTS)
        return NULL;
    int fd = socket(AF_INET, SOCK_DGRAM, 0);
    if (fd < 0)
        return NULL;
    struct sockaddr_in any = {.sin_family = AF_INET};
    any.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (bind(fd, (struct sockaddr *)&any, sizeof any) != 0 ||
        connect(fd, (const struct sockaddr *)&p->server, sizeof p->server) != 0) {
        close(fd);
        return NULL;
    }
    np_client *c = &p->clients[p->n_clients++];
    c->addr = *from;
    c->fd = fd;
    pthread_mutex_lock(&p->lock);
    p->stats.clients = p->n_clients;
    pthread_mutex_unlock(&p->lock);
    return c;
}

static void *proxy_main(void *arg)
{
    np_proxy *p = arg;
    uint8_t buf[65536];
    struct pollfd pfd[NP_MAX_CLIENTS + 1];
    double turn = now_ms(p);
    while (!atomic_load(&p->stop)) {
        double t_turn = now_ms(p);
        pthread_mutex_lock(&p->lock);
        if (t_turn - turn > p->stats.stall_max_ms)
            p->stats.stall_max_ms = t_turn - turn;
        pthread_mutex_unlock(&p->lock);
        turn = t_turn;
        double wait = flush_due(p);
        int timeout = wait < 0 ? 20 : wait > 20 ? 20 : (int)wait;
        pfd[0] = (struct pollfd){.fd = p->listen_fd, .events = POLLIN};
        for (int i = 0; i < p->n_clients; i++)
            pfd[i + 1] = (struct pollfd){.fd = p->clients[i].fd, .events = POLLIN};
        int n = poll(pfd, (nfds_t)(p->n_clients + 1), timeout);
        if (n <= 0)
            continue;
        if (pfd[0].revents & POLLIN) {
            for (;;) {
                struct sockaddr_in from;
                socklen_t fl = sizeof from;
                ssize_t r = recvfrom(p->listen_fd, buf, sizeof buf, MSG_DONTWAIT,
                                     (struct sockaddr *)&from, &fl);
                if (r < 0)
                    break;
                np_client *c = client_for(p, &from);
                if (!c)
                    continue;
                pthread_mutex_lock(&p->lock);
                double t = now_ms(p);
                if (c->up_in > 0 && t - c->up_last_ms > c->up_gap_ms)
                    c->up_gap_ms = t - c->up_last_ms;
                c->up_last_ms = t;
                c->up_in++;
                pthread_mutex_unlock(&p->lock);
                impair(p, 1, c->fd, &p->server, buf, (size_t)r);
            }
        }
        int nc = p->n_clients; /* client_for() may have added one not in pfd */
        for (int i = 0; i < nc && i + 1 <= n + nc; i++) {
            if (!(pfd[i + 1].revents & POLLIN) || pfd[i + 1].fd != p->clients[i].fd)
                continue;
            for (;;) {
                ssize_t r = recv(p->clients[i].fd, buf, sizeof buf, MSG_DONTWAIT);
                if (r < 0)
                    break;
                impair(p, 0, p->listen_fd, &p->clients[i].addr, buf, (size_t)r);
            }
        }
    }
    return NULL;
}

int np_proxy_start(const np_config *cfg, np_proxy **out, char *err, size_t errlen)
{
    *out = NULL;
    np_proxy *p = calloc(1, sizeof *p);
    if (!p) {
        snprintf(err, errlen, "out of memory");
        return -1;
    }
    p->q = calloc(NP_QUEUE, sizeof *p->q);
    p->pool = malloc((size_t)NP_QUEUE * NP_MAX_DGRAM);
    if (cfg->log_cap > 0) {
        p->log_up = (np_log){calloc(cfg->log_cap, sizeof(np_decision)), cfg->log_cap};
        p->log_down = (np_log){calloc(cfg->log_cap, sizeof(np_decision)), cfg->log_cap};
    }
    if (!p->q || !p->pool || (cfg->log_cap > 0 && (!p->log_up.rec || !p->log_down.rec))) {
        snprintf(err, errlen, "out of memory");
        goto fail;
    }
    for (int i = 0; i < NP_QUEUE; i++)
        p->q[i].data = p->pool + (size_t)i * NP_MAX_DGRAM;
    p->up = cfg->up;
    p->down = cfg->down;
    p->rng = cfg->seed ? cfg->seed : 1;
    p->server.sin_family = AF_INET;
    p->server.sin_port = htons(cfg->to_port);
    if (!cfg->to_host || inet_pton(AF_INET, cfg->to_host, &p->server.sin_addr) != 1) {
        snprintf(err, errlen, "bad server address '%s' (numeric IPv4 expected)",
                 cfg->to_host ? cfg->to_host : "");
        goto fail;
    }
    p->listen_fd = socket(AF_INET, SOCK_DGRAM, 0);
    if (p->listen_fd < 0) {
        snprintf(err, errlen, "socket: %s", strerror(errno));
        goto fail;
    }
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons(cfg->listen_port)};
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t al = sizeof a;
    if (bind(p->listen_fd, (struct sockaddr *)&a, sizeof a) != 0 ||
        getsockname(p->listen_fd, (struct sockaddr *)&a, &al) != 0) {
        snprintf(err, errlen, "bind 127.0.0.1:%u: %s", (unsigned)cfg->listen_port, strerror(errno));
        close(p->listen_fd);
        goto fail;
    }
    p->port = ntohs(a.sin_port);
    pthread_mutex_init(&p->lock, NULL);
    atomic_init(&p->stop, 0);
    p->t0 = mono_ms();
    if (pthread_create(&p->thread, NULL, proxy_main, p) != 0) {
        snprintf(err, errlen, "cannot start the proxy thread");
        pthread_mutex_destroy(&p->lock);
        close(p->listen_fd);
        goto fail;
    }
    *out = p;
    return 0;
fail:
    free(p->q);
    free(p->pool);
    free(p->log_up.rec);
    free(p->log_down.rec);
    free(p);
    return -1;
}

uint16_t np_proxy_port(const np_proxy *p)
{
    return p->port;
}

void np_proxy_set(np_proxy *p, const np_impair *up, const np_impair *down)
{
    pthread_mutex_lock(&p->lock);
    if (up)
        p->up = *up;
    if (down)
        p->down = *down;
    pthread_mutex_unlock(&p->lock);
}

int np_proxy_client_port(np_proxy *p, int i, uint16_t *port, uint64_t *up_in, double *up_gap_ms,
                         uint64_t *up_out, double *out_gap_ms)
{
    pthread_mutex_lock(&p->lock);
    int ok = i >= 0 && i < p->n_clients;
    if (ok) {
        *port = ntohs(p->clients[i].addr.sin_port);
        *up_in = p->clients[i].up_in;
        *up_gap_ms = p->clients[i].up_gap_ms;
        *up_out = p->clients[i].up_out;
        *out_gap_ms = p->clients[i].out_gap_ms;
    }
    pthread_mutex_unlock(&p->lock);
    return ok ? 0 : -1;
}

void np_proxy_reset_gaps(np_proxy *p)
{
    pthread_mutex_lock(&p->lock);
    for (int i = 0; i < p->n_clients; i++)
        p->clients[i].up_gap_ms = p->clients[i].out_gap_ms = 0;
    p->stats.stall_max_ms = 0;
    pthread_mutex_unlock(&p->lock);
}

void np_proxy_get_stats(np_proxy *p, np_stats *out)
{
    pthread_mutex_lock(&p->lock);
    *out = p->stats;
    pthread_mutex_unlock(&p->lock);
    uint32_t mem[SK_MEMINFO_VARS];
    socklen_t l = sizeof mem;
    out->listen_drops = -1;
    if (getsockopt(p->listen_fd, SOL_SOCKET, SO_MEMINFO, mem, &l) == 0 &&
        l >= (socklen_t)((SK_MEMINFO_DROPS + 1) * sizeof mem[0]))
        out->listen_drops = mem[SK_MEMINFO_DROPS];
}

size_t np_proxy_get_log(np_proxy *p, np_dir dir, size_t first, np_decision *out, size_t max)
{
    pthread_mutex_lock(&p->lock);
    const np_log *log = dir == NP_UP ? &p->log_up : &p->log_down;
    uint64_t read = dir == NP_UP ? p->stats.up.in : p->stats.down.in;
    size_t have = read < log->cap ? (size_t)read : log->cap, n = 0;
    if (first < have) {
        n = have - first < max ? have - first : max;
        memcpy(out, log->rec + first, n * sizeof *out);
    }
    pthread_mutex_unlock(&p->lock);
    return n;
}

void np_proxy_stop(np_proxy *p)
{
    if (!p)
        return;
    atomic_store(&p->stop, 1);
    pthread_join(p->thread, NULL);
    for (int i = 0; i < p->n_clients; i++)
        close(p->clients[i].fd);
    close(p->listen_fd);
    pthread_mutex_destroy(&p->lock);
    free(p->q);
    free(p->pool);
    free(p->log_up.rec);
    free(p->log_down.rec);
    free(p);
}

int np_impair_parse(const char *spec, np_impair *out)
{
    np_impair im = *out;
    const char *s = spec;
    while (*s) {
        char key[16];
        size_t k = 0;
        while (*s && *s != '=' && *s != ',' && k + 1 < sizeof key)
            key[k++] = *s++;
        key[k] = '\0';
        if (*s != '=')
            return -1;
        s++;
        char *end = NULL;
        double v = strtod(s, &end);
        if (end == s || !(v >= 0) || v > 1e6)
            return -1;
        s = end;
        if (strcmp(key, "loss") == 0 && v <= 100)
            im.loss_pct = v;
        else if (strcmp(key, "delay") == 0)
            im.delay_ms = v;
        else if (strcmp(key, "jitter") == 0)
            im.jitter_ms = v;
        else if (strcmp(key, "dup") == 0 && v <= 100)
            im.dup_pct = v;
        else if (strcmp(key, "reorder") == 0 && v <= 100)
            im.reorder_pct = v;
        else if (strcmp(key, "hold") == 0 && v <= 1000 && v == (int)v)
            im.hold_reliable = (int)v;
        else
            return -1;
        if (*s == ',')
            s++;
        else if (*s)
            return -1;
    }
    *out = im;
    return 0;
}
