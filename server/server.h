/*
 * server.h: the public interface of server/, the authoritative crane-server.
 *
 * A server owns one ENet host on a libuv loop and any number of sessions; each session
 * runs one scenario at a fixed tick and fans snapshots and events out to the clients that
 * joined it with a code. main.c only parses the command line and calls sv_run().
 * docs/server.md describes the command line, the stdout lines and the behaviour.
 */
#ifndef CRANE_SERVER_H
#define CRANE_SERVER_H

#include <stddef.h>
#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SV_MAX_SCENARIOS 1024

/* Everything the command line sets. Fill with sv_config_defaults(), then override. */
typedef struct {
    const char *bind; /* address to bind, "0.0.0.0" by default */
    int port;         /* UDP port, PROTO_DEFAULT_PORT by default; 0 = ephemeral */
    const char *scenarios[SV_MAX_SCENARIOS]; /* one session per file, ids 1, 2, ... */
    int n_scenarios;
    double tick_hz;      /* server tick, 60 */
    double snapshot_hz;  /* viewers' snapshot rate, 20 */
    double operator_hz;  /* operators' snapshot rate, 0 = the tick rate */
    int max_sessions;    /* 64 */
    int max_clients;     /* ENet peers, 256 */
    const char *codes;   /* --codes SPEC for the first session (and admin=CODE), or NULL */
    const char *scenario_dir; /* --scenarios DIR: the library sessions are opened from;
                               * NULL: ./scenarios, else the project's, when present */
    int max_per_address; /* ENet duplicatePeers: connections per IP address, 8 */
    double rate_limit;   /* datagrams/s per source address:port, 200; 0 = off */
    double stats_s;      /* --stats S: a "stats" line on stderr every S s and at exit; 0 = off */
    int udp_batch;       /* 1: sendmmsg/recvmmsg under ENet (server/sv_udp.c), the default */
    const char *data_dir; /* recordings and their catalog, "crane-data" by default */
    int record;           /* 1: every live session is recorded (the default; --no-record) */
    const char *replays[SV_MAX_SCENARIOS]; /* --replay FILE: a replay session per file */
    int n_replays;
    int list_recordings;  /* --list-recordings: print the catalog and exit */
    int list_json;        /* ... as JSON (--json) */
    const char *debrief;  /* --debrief RECORDING: write its debrief and exit */
    int debriefs;         /* 1: a closed recording gets its debrief (default; --no-debrief) */
    double time_scale;    /* --time-scale N: sessions run N times faster than real time (tests);
                           * 1 by default */
} sv_config;

/* Exit codes of crane-server. */
enum { SV_EXIT_OK = 0, SV_EXIT_RUNTIME = 1, SV_EXIT_USAGE = 2 };

void sv_config_defaults(sv_config *cfg);

/* Parses argv into cfg (which must hold the defaults). Returns 0 to run, 1 when --help
 * was printed to out, or -1 after writing a message naming the bad argument into err.
 * The strings in cfg point into argv. */
int sv_args_parse(sv_config *cfg, int argc, char **argv, FILE *out, char *err, size_t errlen);

/* Creates the server, binds, prints the stdout lines (listening, seats, ready) to out,
 * runs the libuv loop until SIGINT/SIGTERM and tears everything down. Returns an
 * SV_EXIT_* code. Logs go to stderr. */
int sv_run(const sv_config *cfg, FILE *out);

/* crane-server --list-recordings: brings the catalog of cfg->data_dir up to date (rows of a
 * process that died are marked incomplete from their files) and prints it to out as a
 * table or JSON. Returns an SV_EXIT_* code; errors go to stderr. */
int sv_list_recordings(const sv_config *cfg, FILE *out);

/* crane-server --debrief RECORDING: re-simulates and scores the recording and writes its
 * debrief beside it (RECORDING with .html for .crec, docs/debrief.md); prints "debrief
 * PATH" to out. When cfg->data_dir's catalog (it is not created) has the recording's row,
 * the row takes the score and deductions ("catalog ID score S"). Returns an SV_EXIT_* code;
 * errors go to stderr. */
int sv_debrief_main(const sv_config *cfg, FILE *out);

#ifdef __cplusplus
}
#endif
#endif
