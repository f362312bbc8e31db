/*
 * bench_udp.c: the load generator's receive path under ENet; see bench_udp.h.
 */
#define _GNU_SOURCE /* recvmmsg */

#include "bench_udp.h"

#include <enet/enet.h>

#include <errno.h>
#include <netinet/in.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>

#define SPARE_MAX 1500 /* ENet's default MTU is 1400: a longer second datagram is dropped */
#define MAX_FD 65536

typedef struct {
    int readable;
    int spare_len; /* 0: empty */
    struct sockaddr_in spare_from;
    unsigned char spare[SPARE_MAX];
} watched;

static watched **W; /* by fd; NULL: not watched */
static int w_cap;
static unsigned long long n_calls, n_datagrams;

int bench_udp_watch(int fd)
{
    if (fd < 0 || fd >= MAX_FD)
        return -1;
    if (fd >= w_cap) {
        int cap = w_cap ? w_cap : 256;
        while (cap <= fd)
            cap *= 2;
        watched **nw = realloc(W, (size_t)cap * sizeof *nw);
        if (!nw)
            return -1;
        memset(nw + w_cap, 0, (size_t)(cap - w_cap) * sizeof *nw);
        W = nw;
        w_cap = cap;
    }
    if (!W[fd] && !(W[fd] = calloc(1, sizeof *W[fd])))
        return -1;
    W[fd]->readable = 1;
    W[fd]->spare_len = 0;
    return 0;
}

void bench_udp_readable(int fd)
{
    if (fd >= 0 && fd < w_cap && W[fd])
        W[fd]->readable = 1;
}

void bench_udp_reset(void)
{
    for (int i = 0; i < w_cap; i++)
        free(W[i]);
    free(W);
    W = NULL;
    w_cap = 0;
}

void bench_udp_counts(unsigned long long *calls, unsigned long long *datagrams)
{
    *calls = n_calls;
    *datagrams = n_datagrams;
}

static void set_address(ENetAddress *a, const struct sockaddr_in *sin)
{
    a->host = sin->sin_addr.s_addr;
    a->port = ntohs(sin->sin_port);
}

/* ENet's own behaviour: one recvmsg(). */
static int receive_direct(ENetSocket s, ENetAddress *a, ENetBuffer *b, size_t n)
{
    struct sockaddr_in sin;
    struct msghdr mh;
    memset(&mh, 0, sizeof mh);
    if (a) {
        mh.msg_name = &sin;
        mh.msg_namelen = sizeof sin;
    }
    mh.msg_iov = (struct iovec *)(void *)b; /* ENetBuffer is laid out as struct iovec */
    mh.msg_iovlen = n;
    ssize_t r = recvmsg(s, &mh, MSG_NOSIGNAL);
    if (r < 0)
        return errno == EWOULDBLOCK ? 0 : -1;
    if (mh.msg_flags & MSG_TRUNC)
        return -1;
    if (a)
        set_address(a, &sin);
    return (int)r;
}

int enet_socket_receive(ENetSocket s, ENetAddress *a, ENetBuffer *b, size_t n)
{
    watched *w = s >= 0 && s < w_cap ? W[s] : NULL;
    if (!w || !a || n != 1)
        return receive_direct(s, a, b, n);
    if (w->spare_len) {
        int len = w->spare_len;
        if ((size_t)len > b[0].dataLength)
            len = (int)b[0].dataLength;
        memcpy(b[0].data, w->spare, (size_t)len);
        set_address(a, &w->spare_from);
        w->spare_len = 0;
        n_datagrams++;
        return len;
    }
    if (!w->readable)
        return 0;
    struct sockaddr_in from[2];
    struct iovec iov[2] = {{.iov_base = b[0].data, .iov_len = b[0].dataLength},
                           {.iov_base = w->spare, .iov_len = SPARE_MAX}};
    struct mmsghdr m[2];
    memset(m, 0, sizeof m);
    for (int i = 0; i < 2; i++) {
        m[i].msg_hdr.msg_name = &from[i];
        m[i].msg_hdr.msg_namelen = sizeof from[i];
        m[i].msg_hdr.msg_iov = &iov[i];
        m[i].msg_hdr.msg_iovlen = 1;
    }
    int r = recvmmsg(s, m, 2, MSG_DONTWAIT, NULL);
    n_calls++;
    if (r < 0) {
        if (errno == EWOULDBLOCK || errno == EAGAIN) {
            w->readable = 0;
            return 0;
        }
        return -1;
    }
    if (r < 2)
        w->readable = 0; /* the socket held one: it is empty until epoll says otherwise */
    else if (!(m[1].msg_hdr.msg_flags & MSG_TRUNC))
        w->spare_len = (int)m[1].msg_len, w->spare_from = from[1];
    if (m[0].msg_hdr.msg_flags & MSG_TRUNC)
        return -1; /* as ENet's own function does */
    set_address(a, &from[0]);
    n_datagrams++;
    return (int)m[0].msg_len;
}
