/*
 * crane_udp_proxy.c: crane-udp-proxy, the impairment proxy of tests/support/netproxy.c as
 * a program, for trying a client against a bad link by hand:
 *
 *   crane-udp-proxy --listen P --to HOST:PORT [--loss PCT] [--delay MS] [--jitter MS]
 *                   [--dup PCT] [--reorder PCT] [--seed N]
 *
 * The settings apply to both directions. It prints "listening 127.0.0.1:PORT" and then
 * reads commands on stdin, one a line: "set loss=0,delay=0,..." (both directions),
 * "stats", "quit". SIGINT or SIGTERM (or "quit") stop it; exit status 0, 2 on bad usage.
 */
#define _POSIX_C_SOURCE 200809L /* sigprocmask, sigpending, poll */

#include "netproxy.h"

#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char usage_text[] =
    "usage: crane-udp-proxy --listen PORT --to HOST:PORT [--loss PCT] [--delay MS]\n"
    "                       [--jitter MS] [--dup PCT] [--reorder PCT] [--seed N]\n"
    "Forwards UDP between clients and a server on loopback, impairing both directions.\n"
    "stdin commands: 'set loss=0,delay=0,jitter=0,dup=0,reorder=0,hold=0', 'stats', 'quit'.\n";

static int num(const char *opt, const char *text, double lo, double hi, double *out)
{
    char *end = NULL;
    errno = 0;
    double v = strtod(text, &end);
    if (end == text || *end != '\0' || errno == ERANGE || !(v >= lo && v <= hi)) {
        fprintf(stderr, "crane-udp-proxy: %s: '%s' is not a number in [%g, %g]\n", opt, text, lo,
                hi);
        return -1;
    }
    *out = v;
    return 0;
}

/* The mean of the delays a direction scheduled (ms), 0 when it scheduled none. */
static double delay_avg(const np_dir_stats *d)
{
    return d->scheduled ? d->delay_sum_ms / (double)d->scheduled : 0.0;
}

static void print_stats(np_proxy *p)
{
    np_stats st;
    np_proxy_get_stats(p, &st);
    printf("stats clients=%d up_in=%llu up_out=%llu up_dropped=%llu up_dup=%llu up_reordered=%llu "
           "down_in=%llu down_out=%llu down_dropped=%llu down_dup=%llu down_reordered=%llu "
           "up_delay_ms_avg=%.1f up_delay_ms_min=%.1f up_delay_ms_max=%.1f "
           "down_delay_ms_avg=%.1f down_delay_ms_min=%.1f down_delay_ms_max=%.1f up_held=%llu "
           "down_held=%llu\n",
           st.clients, (unsigned long long)st.up.in, (unsigned long long)st.up.out,
           (unsigned long long)st.up.dropped, (unsigned long long)st.up.duplicated,
           (unsigned long long)st.up.reordered, (unsigned long long)st.down.in,
           (unsigned long long)st.down.out, (unsigned long long)st.down.dropped,
           (unsigned long long)st.down.duplicated, (unsigned long long)st.down.reordered,
           delay_avg(&st.up), st.up.delay_min_ms, st.up.delay_max_ms, delay_avg(&st.down),
           st.down.delay_min_ms, st.down.delay_max_ms, (unsigned long long)st.up.held,
           (unsigned long long)st.down.held);
    fflush(stdout);
}

int main(int argc, char **argv)
{
    np_config cfg;
    memset(&cfg, 0, sizeof cfg);
    char host[64] = "";
    double v;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--help") == 0) {
            fputs(usage_text, stdout);
            return 0;
        }
        if (i + 1 >= argc) {
            fprintf(stderr, "crane-udp-proxy: %s needs a value\n%s", a, usage_text);
            return 2;
        }
        const char *val = argv[++i];
        if (strcmp(a, "--listen") == 0) {
            if (num(a, val, 0, 65535, &v))
                return 2;
            cfg.listen_port = (uint16_t)v;
        } else if (strcmp(a, "--to") == 0) {
            const char *colon = strrchr(val, ':');
            if (!colon || colon == val || (size_t)(colon - val) >= sizeof host ||
                num(a, colon + 1, 1, 65535, &v)) {
                fprintf(stderr, "crane-udp-proxy: --to: expected HOST:PORT\n");
                return 2;
            }
            memcpy(host, val, (size_t)(colon - val));
            host[colon - val] = '\0';
            cfg.to_port = (uint16_t)v;
        } else if (strcmp(a, "--loss") == 0) {
            if (num(a, val, 0, 100, &cfg.up.loss_pct))
                return 2;
        } else if (strcmp(a, "--delay") == 0) {
            if (num(a, val, 0, 60000, &cfg.up.delay_ms))
                return 2;
        } else if (strcmp(a, "--jitter") == 0) {
            if (num(a, val, 0, 60000, &cfg.up.jitter_ms))
                return 2;
        } else if (strcmp(a, "--dup") == 0) {
            if (num(a, val, 0, 100, &cfg.up.dup_pct))
                return 2;
        } else if (strcmp(a, "--reorder") == 0) {
            if (num(a, val, 0, 100, &cfg.up.reorder_pct))
                return 2;
        } else if (strcmp(a, "--seed") == 0) {
            if (num(a, val, 0, 1e18, &v))
                return 2;
            cfg.seed = (uint64_t)v;
        } else {
            fprintf(stderr, "crane-udp-proxy: unknown option '%s'\n%s", a, usage_text);
            return 2;
        }
    }
    if (!host[0]) {
        fprintf(stderr, "crane-udp-proxy: --to HOST:PORT is required\n%s", usage_text);
        return 2;
    }
    cfg.to_host = host;
    cfg.down = cfg.up;

    /* Blocked before the proxy thread starts, so the thread inherits the mask and the
     * signals stay pending for the main loop to see. */
    sigset_t stop;
    sigemptyset(&stop);
    sigaddset(&stop, SIGINT);
    sigaddset(&stop, SIGTERM);
    sigprocmask(SIG_BLOCK, &stop, NULL);

    np_proxy *p = NULL;
    char err[256];
    if (np_proxy_start(&cfg, &p, err, sizeof err) != 0) {
        fprintf(stderr, "crane-udp-proxy: %s\n", err);
        return 1;
    }
    printf("listening 127.0.0.1:%u\n", (unsigned)np_proxy_port(p));
    fflush(stdout);

    int stdin_open = 1;
    char line[256];
    size_t len = 0;
    for (;;) {
        sigset_t pending;
        if (sigpending(&pending) == 0 &&
            (sigismember(&pending, SIGINT) == 1 || sigismember(&pending, SIGTERM) == 1))
            break;
        struct pollfd pf = {.fd = 0, .events = POLLIN};
        if (!stdin_open || poll(&pf, 1, 100) <= 0) {
            if (!stdin_open)
                poll(NULL, 0, 100);
            continue;
        }
        char c;
        ssize_t r = read(0, &c, 1);
        if (r <= 0) {
            stdin_open = 0;
            continue;
        }
        if (c != '\n') {
            if (len + 1 < sizeof line)
                line[len++] = c;
            continue;
        }
        line[len] = '\0';
        len = 0;
        if (strcmp(line, "quit") == 0)
            break;
        if (strcmp(line, "stats") == 0) {
            print_stats(p);
        } else if (strncmp(line, "set ", 4) == 0) {
            np_impair im = cfg.up;
            if (np_impair_parse(line + 4, &im) != 0) {
                printf("error: bad setting '%s'\n", line + 4);
            } else {
                cfg.up = im;
                np_proxy_set(p, &im, &im);
                printf("ok\n");
            }
            fflush(stdout);
        } else if (line[0]) {
            printf("error: unknown command '%s'\n", line);
            fflush(stdout);
        }
    }
    print_stats(p);
    np_proxy_stop(p);
    return 0;
}
