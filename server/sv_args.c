/*
 * sv_args.c: crane-server's command line. Every option is checked here, before anything is
 * loaded or bound, so a typo exits with status 2 and a message naming the option.
 */
#include "server_local.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static const char usage_text[] =
    "usage: crane-server [options]\n"
    "The authoritative crane-rehearsal server: one ENet UDP host, one session per scenario.\n"
    "\n"
    "  --bind ADDR          address to bind (default 0.0.0.0)\n"
    "  --port P             UDP port (default 7771; 0 = any free port)\n"
    "  --scenario FILE      start a session running FILE (repeatable; ids 1, 2, ...)\n"
    "  --tick HZ            server tick rate (default 60)\n"
    "  --snapshot-hz HZ     snapshots per second to viewers (default 20)\n"
    "  --operator-hz HZ     snapshots per second to operators (default: the tick rate)\n"
    "  --max-sessions N     most sessions (default 64)\n"
    "  --max-clients N      most connected clients (default 256)\n"
    "  --max-per-address N  most connections from one IP address (default 8)\n"
    "  --rate-limit N       datagrams per second per source before dropping (default 200,\n"
    "                       burst 2 s worth; 0 = off)\n"
    "  --stats S            a 'stats' line on stderr every S seconds and at exit (ticks,\n"
    "                       late ticks, CPU, ENet traffic; for benchmarks; default off)\n"
    "  --udp-batch on|off   many datagrams per system call (sendmmsg/recvmmsg; default on)\n"
    "  --data-dir DIR       recordings and their catalog (default ./crane-data)\n"
    "  --no-record          do not record the live sessions\n"
    "  --replay FILE        host a replay session of a recording (repeatable)\n"
    "  --list-recordings    print the catalog of DIR's recordings and exit (--json: as JSON)\n"
    "  --codes SPEC         join codes for the first session: ROLE[:CRANE]=CODE,...\n"
    "                       e.g. operator:TC1=1111,signal=2222,instructor=3333,observer=4444;\n"
    "                       seats without one get a random 6-digit code\n"
    "  --help               this text\n"
    "\n"
    "stdout: 'listening ADDR:PORT', one 'seat SESSION ROLE CRANE|- CODE' line per seat, 'ready'.\n"
    "Logs go to stderr. Exit status: 0 after SIGINT/SIGTERM, 1 runtime failure, 2 bad arguments\n"
    "or scenario. See docs/server.md.\n";

static int parse_long(const char *text, long lo, long hi, long *out)
{
    char *end;
    errno = 0;
    long v = strtol(text, &end, 10);
    if (errno || end == text || *end || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
}

static int parse_hz(const char *text, double lo, double hi, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(text, &end);
    if (errno || end == text || *end || !isfinite(v) || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
}

int sv_args_parse(sv_config *cfg, int argc, char **argv, FILE *out, char *err, size_t errlen)
{
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            fputs(usage_text, out);
            return 1;
        }
        if (strcmp(a, "--no-record") == 0) {
            cfg->record = 0;
            continue;
        }
        if (strcmp(a, "--list-recordings") == 0) {
            cfg->list_recordings = 1;
            continue;
        }
        if (strcmp(a, "--json") == 0) {
            cfg->list_json = 1;
            continue;
        }
        static const char *const with_value[] = {
            "--bind",        "--port",         "--scenario",    "--tick",  "--snapshot-hz",
            "--operator-hz", "--max-sessions", "--max-clients", "--codes", "--max-per-address",
            "--rate-limit",  "--stats",        "--udp-batch",   "--data-dir", "--replay"};
        int known = 0;
        for (size_t k = 0; k < sizeof with_value / sizeof with_value[0]; k++)
            if (strcmp(a, with_value[k]) == 0)
                known = 1;
        if (!known) {
            snprintf(err, errlen, "unknown option '%s' (try --help)", a);
            return -1;
        }
        if (i + 1 >= argc) {
            snprintf(err, errlen, "%s needs a value", a);
            return -1;
        }
        const char *v = argv[++i];
        long l;
        if (strcmp(a, "--bind") == 0) {
            cfg->bind = v;
        } else if (strcmp(a, "--port") == 0) {
            if (parse_long(v, 0, 65535, &l) < 0) {
                snprintf(err, errlen, "--port: '%s' is not a port number (0-65535)", v);
                return -1;
            }
            cfg->port = (int)l;
        } else if (strcmp(a, "--scenario") == 0) {
            if (cfg->n_scenarios >= SV_MAX_SCENARIOS) {
                snprintf(err, errlen, "--scenario: at most %d", SV_MAX_SCENARIOS);
                return -1;
            }
            cfg->scenarios[cfg->n_scenarios++] = v;
        } else if (strcmp(a, "--tick") == 0) {
            if (parse_hz(v, 1, 1000, &cfg->tick_hz) < 0) {
                snprintf(err, errlen, "--tick: '%s' is not a rate in 1..1000 Hz", v);
                return -1;
            }
        } else if (strcmp(a, "--snapshot-hz") == 0) {
            if (parse_hz(v, 1, 1000, &cfg->snapshot_hz) < 0) {
                snprintf(err, errlen, "--snapshot-hz: '%s' is not a rate in 1..1000 Hz", v);
                return -1;
            }
        } else if (strcmp(a, "--operator-hz") == 0) {
            if (parse_hz(v, 1, 1000, &cfg->operator_hz) < 0) {
                snprintf(err, errlen, "--operator-hz: '%s' is not a rate in 1..1000 Hz", v);
                return -1;
            }
        } else if (strcmp(a, "--max-sessions") == 0) {
            if (parse_long(v, 1, SV_MAX_SCENARIOS, &l) < 0) {
                snprintf(err, errlen, "--max-sessions: '%s' is not in 1..%d", v, SV_MAX_SCENARIOS);
                return -1;
            }
            cfg->max_sessions = (int)l;
        } else if (strcmp(a, "--max-clients") == 0) {
            if (parse_long(v, 1, 4095, &l) < 0) {
                snprintf(err, errlen, "--max-clients: '%s' is not in 1..4095", v);
                return -1;
            }
            cfg->max_clients = (int)l;
        } else if (strcmp(a, "--max-per-address") == 0) {
            if (parse_long(v, 1, 4095, &l) < 0) {
                snprintf(err, errlen, "--max-per-address: '%s' is not in 1..4095", v);
                return -1;
            }
            cfg->max_per_address = (int)l;
        } else if (strcmp(a, "--rate-limit") == 0) {
            if (parse_hz(v, 0, 1e6, &cfg->rate_limit) < 0) {
                snprintf(err, errlen, "--rate-limit: '%s' is not in 0..1000000", v);
                return -1;
            }
        } else if (strcmp(a, "--stats") == 0) {
            if (parse_hz(v, 0, 3600, &cfg->stats_s) < 0) {
                snprintf(err, errlen, "--stats: '%s' is not a number of seconds in 0..3600", v);
                return -1;
            }
        } else if (strcmp(a, "--udp-batch") == 0) {
            if (strcmp(v, "on") != 0 && strcmp(v, "off") != 0) {
                snprintf(err, errlen, "--udp-batch: '%s' is not on or off", v);
                return -1;
            }
            cfg->udp_batch = strcmp(v, "on") == 0;
        } else if (strcmp(a, "--data-dir") == 0) {
            if (!v[0]) {
                snprintf(err, errlen, "--data-dir: empty path");
                return -1;
            }
            cfg->data_dir = v;
        } else if (strcmp(a, "--replay") == 0) {
            if (cfg->n_replays >= SV_MAX_SCENARIOS) {
                snprintf(err, errlen, "--replay: at most %d", SV_MAX_SCENARIOS);
                return -1;
            }
            cfg->replays[cfg->n_replays++] = v;
        } else if (strcmp(a, "--codes") == 0) {
            sv_code_spec specs[SV_MAX_CODE_SPECS];
            int n;
            if (sv_codes_parse(v, specs, SV_MAX_CODE_SPECS, &n, err, errlen) != 0)
                return -1;
            cfg->codes = v;
        }
    }
    return 0;
}
