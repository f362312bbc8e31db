/*
 * sv_udp.c: batched UDP input and output under ENet (recvmmsg() and sendmmsg()).
 *
 * ENet sends and receives one datagram per system call: its enet_socket_send() and
 * enet_socket_receive() (unix.c) wrap one sendmsg() or recvmsg() each. Under load the server
 * moves about 200 datagrams per session-second, and on this project's virtual machines a
 * system call costs more than the kernel's work on the datagram itself.
 *
 * ENet's protocol code calls both functions through the shared library's procedure linkage
 * table, and an executable's own definitions come first in the dynamic linker's lookup order.
 * So this file defines both, and ENet's calls land here (ELF symbol interposition; a static
 * libenet.a would instead fail to link with a duplicate symbol, which is loud, not wrong):
 *  - a send to the attached socket copies the datagram into a queue and reports it sent;
 *    sv_udp_flush() hands the queue to the kernel with sendmmsg(), SV_UDP_SEND_BATCH at a
 *    time. The loop calls it at the end of every callback that ran ENet (sv_net.c), so
 *    nothing waits longer than the callback it was sent in. A datagram the kernel refuses is
 *    lost, as a datagram may be; ENet resends what was reliable;
 *  - a receive on the attached socket is served from an array that one recvmmsg() fills
 *    with up to SV_UDP_RECV_BATCH datagrams; a datagram too large for ENet's buffer is
 *    skipped and counted (ENet's own code would have ended its receive loop on it);
 *  - every other socket (none in crane-server today) goes straight to sendmsg() and
 *    recvmsg(), exactly as ENet's own functions do.
 * ENet is single-threaded and so is the server: the state here is one static struct, used
 * only from the loop's thread. sv_udp_stats() tells whether ENet's calls really came here.
 */
#define _GNU_SOURCE /* sendmmsg, recvmmsg */

#include "server_local.h"

#include <enet/enet.h>

#include <errno.h>
#include <linux/sock_diag.h> /* SK_MEMINFO_DROPS */
#include <netinet/in.h>
#include <string.h>
#include <sys/socket.h>

#define SV_UDP_SEND_BATCH 256
#define SV_UDP_SEND_QUEUE 1024 /* datagrams queued before a flush is forced */
#define SV_UDP_DGRAM_MAX 1500  /* ENet's default MTU is 1400 */
#define SV_UDP_RECV_BATCH 64
#define SV_UDP_RECV_MAX ENET_PROTOCOL_MAXIMUM_MTU

static struct {
    int fd; /* -1: nothing attached */
    /* Send queue. */
    int n_out;
    struct mmsghdr out_msg[SV_UDP_SEND_QUEUE];
    struct iovec out_iov[SV_UDP_SEND_QUEUE];
    struct sockaddr_in out_addr[SV_UDP_SEND_QUEUE];
    unsigned char out_data[SV_UDP_SEND_QUEUE][SV_UDP_DGRAM_MAX];
    /* Receive batch: in_next..n_in-1 not yet handed to ENet. */
    int n_in, in_next;
    struct mmsghdr in_msg[SV_UDP_RECV_BATCH];
    struct iovec in_iov[SV_UDP_RECV_BATCH];
    struct sockaddr_in in_addr[SV_UDP_RECV_BATCH];
    unsigned char in_data[SV_UDP_RECV_BATCH][SV_UDP_RECV_MAX];
    sv_udp_stats_t st;
} U = {.fd = -1};

int sv_udp_set_buffers(int fd, int want)
{
    /* The kernel caps a request at net.core.rmem_max / wmem_max and doubles it for its own
     * bookkeeping; what it granted is read back. A refused request leaves ENet's size. */
    (void)setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &want, sizeof want);
    (void)setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &want, sizeof want);
    int got;
    socklen_t l = sizeof got;
    return getsockopt(fd, SOL_SOCKET, SO_RCVBUF, &got, &l) == 0 ? got : -1;
}

long long sv_udp_kernel_drops(int fd)
{
    uint32_t mem[SK_MEMINFO_VARS];
    socklen_t l = sizeof mem;
    if (fd < 0 || getsockopt(fd, SOL_SOCKET, SO_MEMINFO, mem, &l) != 0 ||
        l < (socklen_t)((SK_MEMINFO_DROPS + 1) * sizeof mem[0]))
        return -1;
    return mem[SK_MEMINFO_DROPS];
}

void sv_udp_attach(int fd)
{
    U.fd = fd;
    U.n_out = 0;
    U.n_in = U.in_next = 0;
}

void sv_udp_detach(void)
{
    sv_udp_flush();
    U.fd = -1;
    U.n_in = U.in_next = 0;
}

const sv_udp_stats_t *sv_udp_stats(void)
{
    return &U.st;
}

int sv_udp_pending(void)
{
    return U.fd >= 0 && U.in_next < U.n_in;
}

void sv_udp_flush(void)
{
    int i = 0;
    while (i < U.n_out) {
        int n = U.n_out - i < SV_UDP_SEND_BATCH ? U.n_out - i : SV_UDP_SEND_BATCH;
        int r = sendmmsg(U.fd, &U.out_msg[i], (unsigned)n, MSG_NOSIGNAL);
        U.st.send_calls++;
        if (r > 0) {
            i += r;
        } else if (r < 0 && errno == EINTR) {
            continue;
        } else {
            /* The datagram at i was refused (a full buffer, an unreachable address): it is
             * lost, the rest still go. */
            U.st.send_errors++;
            i++;
        }
    }
    U.n_out = 0;
}

/* One datagram, gathered from ENet's buffers, straight to the kernel (ENet's own code). */
static int send_direct(ENetSocket s, const ENetAddress *a, const ENetBuffer *b, size_t n)
{
    struct sockaddr_in sin;
    struct msghdr mh;
    memset(&mh, 0, sizeof mh);
    if (a) {
        memset(&sin, 0, sizeof sin);
        sin.sin_family = AF_INET;
        sin.sin_port = htons(a->port);
        sin.sin_addr.s_addr = a->host;
        mh.msg_name = &sin;
        mh.msg_namelen = sizeof sin;
    }
    mh.msg_iov = (struct iovec *)(void *)b; /* ENetBuffer is laid out as struct iovec */
    mh.msg_iovlen = n;
    ssize_t r = sendmsg(s, &mh, MSG_NOSIGNAL);
    if (r < 0)
        return errno == EWOULDBLOCK ? 0 : -1;
    return (int)r;
}

int enet_socket_send(ENetSocket s, const ENetAddress *a, const ENetBuffer *b, size_t n)
{
    size_t len = 0;
    for (size_t k = 0; k < n; k++)
        len += b[k].dataLength;
    if (s != U.fd || !a || len > SV_UDP_DGRAM_MAX)
        return send_direct(s, a, b, n);
    if (U.n_out == SV_UDP_SEND_QUEUE)
        sv_udp_flush();
    int i = U.n_out++;
    unsigned char *p = U.out_data[i];
    for (size_t k = 0; k < n; k++) {
        memcpy(p, b[k].data, b[k].dataLength);
        p += b[k].dataLength;
    }
    struct sockaddr_in *sin = &U.out_addr[i];
    memset(sin, 0, sizeof *sin);
    sin->sin_family = AF_INET;
    sin->sin_port = htons(a->port);
    sin->sin_addr.s_addr = a->host;
    U.out_iov[i] = (struct iovec){.iov_base = U.out_data[i], .iov_len = len};
    U.out_msg[i] = (struct mmsghdr){.msg_hdr = {.msg_name = sin,
                                                .msg_namelen = sizeof *sin,
                                                .msg_iov = &U.out_iov[i],
                                                .msg_iovlen = 1}};
    U.st.sends++;
    return (int)len;
}

/* One datagram straight from the kernel (ENet's own code). */
static int receive_direct(ENetSocket s, ENetAddress *a, ENetBuffer *b, size_t n)
{
    struct sockaddr_in sin;
    struct msghdr mh;
    memset(&mh, 0, sizeof mh);
    if (a) {
        mh.msg_name = &sin;
        mh.msg_namelen = sizeof sin;
    }
    mh.msg_iov = (struct iovec *)(void *)b;
    mh.msg_iovlen = n;
    ssize_t r = recvmsg(s, &mh, MSG_NOSIGNAL);
    if (r < 0)
        return errno == EWOULDBLOCK ? 0 : -1;
    if (mh.msg_flags & MSG_TRUNC)
        return -1;
    if (a) {
        a->host = sin.sin_addr.s_addr;
        a->port = ntohs(sin.sin_port);
    }
    return (int)r;
}

/* Refills the receive batch. Returns the number of datagrams in it (0: none waiting), or -1
 * on a socket error. */
static int refill(void)
{
    for (int i = 0; i < SV_UDP_RECV_BATCH; i++) {
        U.in_iov[i] = (struct iovec){.iov_base = U.in_data[i], .iov_len = SV_UDP_RECV_MAX};
        U.in_msg[i] = (struct mmsghdr){.msg_hdr = {.msg_name = &U.in_addr[i],
                                                   .msg_namelen = sizeof U.in_addr[i],
                                                   .msg_iov = &U.in_iov[i],
                                                   .msg_iovlen = 1}};
    }
    U.n_in = U.in_next = 0;
    int r;
    do {
        r = recvmmsg(U.fd, U.in_msg, SV_UDP_RECV_BATCH, MSG_DONTWAIT, NULL);
    } while (r < 0 && errno == EINTR);
    U.st.receive_calls++;
    if (r < 0)
        return errno == EWOULDBLOCK || errno == EAGAIN ? 0 : -1;
    U.n_in = r;
    return r;
}

int enet_socket_receive(ENetSocket s, ENetAddress *a, ENetBuffer *b, size_t n)
{
    if (s != U.fd || !a || n != 1)
        return receive_direct(s, a, b, n);
    for (;;) {
        if (U.in_next == U.n_in) {
            int r = refill();
            if (r <= 0)
                return r;
        }
        const struct mmsghdr *m = &U.in_msg[U.in_next++];
        if ((m->msg_hdr.msg_flags & MSG_TRUNC) || m->msg_len > b[0].dataLength ||
            m->msg_hdr.msg_namelen != sizeof(struct sockaddr_in)) {
            U.st.skipped++;
            continue;
        }
        const struct sockaddr_in *sin = m->msg_hdr.msg_name;
        a->host = sin->sin_addr.s_addr;
        a->port = ntohs(sin->sin_port);
        memcpy(b[0].data, m->msg_hdr.msg_iov[0].iov_base, m->msg_len);
        U.st.receives++;
        return (int)m->msg_len;
    }
}
