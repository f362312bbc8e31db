/*
 * sv_args.c: crane-server's command line, read with getopt_long() as the other programs
 * read theirs ("--port 0", "--port=0", unique abbreviations, "--" ends the options). Every
 * option is checked here, before anything is loaded or bound, so a typo exits with status 2
 * and a message naming the option.
 */
#include "server_local.h"

#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

static const char usage_text[] =
    "usage: crane-server [options]\n"
    "The authoritative crane-rehearsal server: one ENet UDP host, one session per scenario.\n"
    "\n"
    "  --bind ADDR          address to bind (default 0.0.0.0)\n"
    "  --port P             UDP port (default 7771; 0 = any free port)\n"
    "  --scenario FILE      start a session running FILE (repeatable; ids 1, 2, ...)\n"
    "  --scenarios DIR      the scenario library an admin opens sessions from (default:\n"
    "                       ./scenarios, else the project's scenarios/, when present)\n"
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
    "  --no-debrief         do not write a debrief when a recording closes\n"
    "  --replay FILE        host a replay session of a recording (repeatable)\n"
    "  --list-recordings    print the catalog of DIR's recordings and exit (--json: as JSON)\n"
    "  --debrief RECORDING  write RECORDING's debrief (the .html beside it), score its row in\n"
    "                       the catalog of --data-dir (when there is one) and exit\n"
    "  --time-scale N       run N times faster than real time (0.1..64, default 1): every\n"
    "                       session's ticks, deadman and timers go by a clock N times as\n"
    "                       fast; the steps, recordings and events stay the same in ticks\n"
    "  --codes SPEC         join codes for the first session: ROLE[:CRANE]=CODE,...\n"
    "                       e.g. operator:TC1=1111,signal=2222,instructor=3333,observer=4444;\n"
    "                       seats without one get a random 6-digit code; admin=CODE sets the\n"
    "                       admin code (opens and ends sessions; random when not given)\n"
    "  --help               this text\n"
    "\n"
    "stdout: 'listening ADDR:PORT', 'admin CODE', one 'seat SESSION ROLE CRANE|- CODE' line per\n"
    "seat, 'ready'.\n"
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

enum {
    OPT_BIND = 256, /* above every char, so getopt_long's optopt tells them apart */
    OPT_PORT,
    OPT_SCENARIO,
    OPT_TICK,
    OPT_SNAPSHOT_HZ,
    OPT_OPERATOR_HZ,
    OPT_MAX_SESSIONS,
    OPT_MAX_CLIENTS,
    OPT_CODES,
    OPT_MAX_PER_ADDRESS,
    OPT_RATE_LIMIT,
    OPT_STATS,
    OPT_UDP_BATCH,
    OPT_DATA_DIR,
    OPT_REPLAY,
    OPT_NO_RECORD,
    OPT_NO_DEBRIEF,
    OPT_LIST_RECORDINGS,
    OPT_JSON,
    OPT_DEBRIEF,
    OPT_TIME_SCALE,
    OPT_SCENARIOS,
};

static const struct option long_options[] = {
    {"help", no_argument, NULL, 'h'},
    {"bind", required_argument, NULL, OPT_BIND},
    {"port", required_argument, NULL, OPT_PORT},
    {"scenario", required_argument, NULL, OPT_SCENARIO},
    {"tick", required_argument, NULL, OPT_TICK},
    {"snapshot-hz", required_argument, NULL, OPT_SNAPSHOT_HZ},
    {"operator-hz", required_argument, NULL, OPT_OPERATOR_HZ},
    {"max-sessions", required_argument, NULL, OPT_MAX_SESSIONS},
    {"max-clients", required_argument, NULL, OPT_MAX_CLIENTS},
    {"codes", required_argument, NULL, OPT_CODES},
    {"max-per-address", required_argument, NULL, OPT_MAX_PER_ADDRESS},
    {"rate-limit", required_argument, NULL, OPT_RATE_LIMIT},
    {"stats", required_argument, NULL, OPT_STATS},
    {"udp-batch", required_argument, NULL, OPT_UDP_BATCH},
    {"data-dir", required_argument, NULL, OPT_DATA_DIR},
    {"replay", required_argument, NULL, OPT_REPLAY},
    {"no-record", no_argument, NULL, OPT_NO_RECORD},
    {"no-debrief", no_argument, NULL, OPT_NO_DEBRIEF},
    {"list-recordings", no_argument, NULL, OPT_LIST_RECORDINGS},
    {"json", no_argument, NULL, OPT_JSON},
    {"debrief", required_argument, NULL, OPT_DEBRIEF},
    {"time-scale", required_argument, NULL, OPT_TIME_SCALE},
    {"scenarios", required_argument, NULL, OPT_SCENARIOS},
    {NULL, 0, NULL, 0},
};

/* The options that take a number: its range, where it goes, and how a refusal names what
 * it wanted: "--tick: '0' is not " WHAT LO SEP HI UNIT, "a rate in 1..1000 Hz". */
typedef struct {
    int opt;
    int whole; /* an int field, the value a whole number */
    double lo, hi;
    size_t offset; /* of the int or double in sv_config */
    const char *what, *sep, *unit;
} number_option;

static const number_option number_options[] = {
    {OPT_PORT, 1, 0, 65535, offsetof(sv_config, port), "a port number (", "-", ")"},
    {OPT_TICK, 0, 1, 1000, offsetof(sv_config, tick_hz), "a rate in ", "..", " Hz"},
    {OPT_SNAPSHOT_HZ, 0, 1, 1000, offsetof(sv_config, snapshot_hz), "a rate in ", "..", " Hz"},
    {OPT_OPERATOR_HZ, 0, 1, 1000, offsetof(sv_config, operator_hz), "a rate in ", "..", " Hz"},
    {OPT_MAX_SESSIONS, 1, 1, SV_MAX_SCENARIOS, offsetof(sv_config, max_sessions), "in ", "..", ""},
    {OPT_MAX_CLIENTS, 1, 1, 4095, offsetof(sv_config, max_clients), "in ", "..", ""},
    {OPT_MAX_PER_ADDRESS, 1, 1, 4095, offsetof(sv_config, max_per_address), "in ", "..", ""},
    {OPT_RATE_LIMIT, 0, 0, 1e6, offsetof(sv_config, rate_limit), "in ", "..", ""},
    {OPT_TIME_SCALE, 0, 0.1, 64, offsetof(sv_config, time_scale), "a factor in ", "..", ""},
    {OPT_STATS, 0, 0, 3600, offsetof(sv_config, stats_s), "a number of seconds in ", "..", ""},
};

static const char *option_name(int opt)
{
    for (const struct option *lo = long_options; lo->name; lo++)
        if (lo->val == opt)
            return lo->name;
    return "?";
}

/* A numeric option's value into its field: 0, or -1 with err filled. */
static int apply_number(sv_config *cfg, const number_option *no, const char *v, char *err,
                        size_t errlen)
{
    char *field = (char *)cfg + no->offset;
    int rc;
    if (no->whole) {
        long l;
        rc = parse_long(v, (long)no->lo, (long)no->hi, &l);
        if (rc == 0)
            *(int *)(void *)field = (int)l;
    } else {
        rc = parse_hz(v, no->lo, no->hi, (double *)(void *)field);
    }
    if (rc == 0)
        return 0;
    snprintf(err, errlen, "--%s: '%s' is not %s%.10g%s%.10g%s", option_name(no->opt), v, no->what,
             no->lo, no->sep, no->hi, no->unit);
    return -1;
}

/* A repeatable file option (--scenario, --replay): v appended to files[*n]. */
static int add_file(const char **files, int *n, int opt, const char *v, char *err, size_t errlen)
{
    if (*n >= SV_MAX_SCENARIOS) {
        snprintf(err, errlen, "--%s: at most %d", option_name(opt), SV_MAX_SCENARIOS);
        return -1;
    }
    files[(*n)++] = v;
    return 0;
}

/* A path option that must not be empty. */
static int set_path(const char **path, int opt, const char *v, char *err, size_t errlen)
{
    if (!v[0]) {
        snprintf(err, errlen, "--%s: empty path", option_name(opt));
        return -1;
    }
    *path = v;
    return 0;
}

/* One option with its value v (NULL for a flag). 0, or -1 with err filled. */
static int apply(sv_config *cfg, int opt, const char *v, char *err, size_t errlen)
{
    for (size_t i = 0; i < sizeof number_options / sizeof number_options[0]; i++)
        if (number_options[i].opt == opt)
            return apply_number(cfg, &number_options[i], v, err, errlen);
    switch (opt) {
    case OPT_NO_RECORD:
        cfg->record = 0;
        break;
    case OPT_NO_DEBRIEF:
        cfg->debriefs = 0;
        break;
    case OPT_LIST_RECORDINGS:
        cfg->list_recordings = 1;
        break;
    case OPT_JSON:
        cfg->list_json = 1;
        break;
    case OPT_BIND:
        if (strchr(v, ':')) {
            snprintf(err, errlen,
                     "--bind: '%s' is an IPv6 address; ENet 1.3 speaks IPv4 only (bind an IPv4 "
                     "address, e.g. 127.0.0.1 or 0.0.0.0)",
                     v);
            return -1;
        }
        cfg->bind = v;
        break;
    case OPT_SCENARIO:
        return add_file(cfg->scenarios, &cfg->n_scenarios, opt, v, err, errlen);
    case OPT_REPLAY:
        return add_file(cfg->replays, &cfg->n_replays, opt, v, err, errlen);
    case OPT_UDP_BATCH:
        if (strcmp(v, "on") != 0 && strcmp(v, "off") != 0) {
            snprintf(err, errlen, "--udp-batch: '%s' is not on or off", v);
            return -1;
        }
        cfg->udp_batch = strcmp(v, "on") == 0;
        break;
    case OPT_DATA_DIR:
        return set_path(&cfg->data_dir, opt, v, err, errlen);
    case OPT_DEBRIEF:
        return set_path(&cfg->debrief, opt, v, err, errlen);
    case OPT_CODES: {
        sv_code_spec specs[SV_MAX_CODE_SPECS];
        char rest[1024], admin[PROTO_CODE_LEN + 1];
        int n;
        if (sv_args_split_admin(v, rest, sizeof rest, admin, err, errlen) != 0)
            return -1;
        if (rest[0] && sv_codes_parse(rest, specs, SV_MAX_CODE_SPECS, &n, err, errlen) != 0)
            return -1;
        cfg->codes = v;
        break;
    }
    case OPT_SCENARIOS:
        cfg->scenario_dir = v;
        break;
    }
    return 0;
}

int sv_args_parse(sv_config *cfg, int argc, char **argv, FILE *out, char *err, size_t errlen)
{
    /* getopt_long() keeps its place in globals: 0 restarts the scan (glibc, musl), so the
     * unit tests may parse several command lines in one process. */
    optind = 0;
    opterr = 0; /* the messages go to err, for main() to print */
    int c;
    while ((c = getopt_long(argc, argv, ":h", long_options, NULL)) != -1) {
        if (c == 'h') {
            fputs(usage_text, out);
            return 1;
        }
        if (c == ':' || c == '?') {
            /* crane-server's main() puts the program's name in front of every refusal. */
            sim_option_error(err, errlen, NULL, long_options, c, optopt, argv[optind - 1]);
            return -1;
        }
        if (apply(cfg, c, optarg, err, errlen) != 0)
            return -1;
    }
    if (optind < argc) {
        snprintf(err, errlen, "unexpected argument '%s' (see --help)", argv[optind]);
        return -1;
    }
    return 0;
}

int sv_args_split_admin(const char *spec, char *rest, size_t restlen,
                        char admin[PROTO_CODE_LEN + 1], char *err, size_t errlen)
{
    admin[0] = '\0';
    if (restlen == 0)
        return SV_EINVAL;
    rest[0] = '\0';
    size_t used = 0;
    const char *p = spec;
    while (*p) {
        const char *end = strchr(p, ',');
        size_t n = end ? (size_t)(end - p) : strlen(p);
        if (n > 6 && strncmp(p, "admin=", 6) == 0) {
            char code[64];
            snprintf(code, sizeof code, "%.*s", (int)(n - 6 < 63 ? n - 6 : 63), p + 6);
            if (admin[0]) {
                snprintf(err, errlen, "--codes: admin given twice");
                return SV_ECODES;
            }
            if (n - 6 > PROTO_CODE_LEN || !sv_codes_valid(code)) {
                snprintf(
                    err, errlen,
                    "--codes: admin code '%.20s' is not a code (at most %d characters, at least "
                    "4 letters or digits, dashes between)",
                    code, PROTO_CODE_LEN);
                return SV_ECODES;
            }
            memcpy(admin, code, n - 6);
            admin[n - 6] = '\0';
        } else {
            if (used + n + 2 > restlen) {
                snprintf(err, errlen, "--codes: too long");
                return SV_ECODES;
            }
            if (used)
                rest[used++] = ',';
            memcpy(rest + used, p, n);
            used += n;
            rest[used] = '\0';
        }
        p = end ? end + 1 : p + n;
    }
    return 0;
}
