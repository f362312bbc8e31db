/*
 * bench_udp.h: the load generator's receive path under ENet (bench_udp.c).
 *
 * bench_net runs over a thousand bots, each an ENet host with its own socket, in one process
 * on one core. ENet reads a socket until recvmsg() fails with EAGAIN, and a bot's service
 * calls ENet more than once, so each datagram cost a bot three recvmsg() calls; the system
 * calls, not the bots, limited how many the generator could run. bench_udp.c defines ENet's
 * enet_socket_receive() (the executable's definition comes first in the dynamic linker's
 * lookup, so ENet's calls land there). For a watched socket it reads only when epoll said
 * the socket was readable, two datagrams per recvmmsg(), and knows the socket empty when
 * fewer came. Sockets not watched are read exactly as ENet's own function reads them.
 */
#ifndef CRANE_BENCH_UDP_H
#define CRANE_BENCH_UDP_H

/* From now on fd is read only after bench_udp_readable(fd) (it starts readable). The caller
 * must poll it level-triggered and call bench_udp_readable() whenever it is reported.
 * Returns 0, or -1 when fd is out of range or no memory is left. */
int bench_udp_watch(int fd);
/* fd was reported readable. */
void bench_udp_readable(int fd);
/* Forgets every watched socket (before they are closed). */
void bench_udp_reset(void);
/* Receive system calls made for watched sockets, and datagrams handed to ENet from them. */
void bench_udp_counts(unsigned long long *calls, unsigned long long *datagrams);

#endif
