/*
 * main.c: crane-client's command line. It picks the mode (--headless: headless_run(), the
 * bot; otherwise windowed_run(), the window, when built with GLFW and libepoxy) and hands
 * it the parsed options. Usage and exit statuses: docs/client.md, docs/operating.md.
 */
#include "app.h"
#include "protocol.h"

#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char usage_text[] =
    "usage: crane-client --connect HOST[:PORT] --code CODE [options]\n"
    "       crane-client --headless --connect HOST[:PORT] --code CODE [options]\n"
    "Joins a crane-server session in a window (operator, signal person, instructor or\n"
    "observer: the code decides), or headless as a bot.\n"
    "\n"
    "  --headless           run without a window\n"
    "  --connect HOST[:PORT] server address (default port 7771)\n"
    "  --code CODE          join code; it decides the session and the role\n"
    "  --name NAME          display name (default \"headless\")\n"
    "  --script FILE        input script (docs/script-format.md), in server time from the join:\n"
    "                       an operator sends its levers, a signal person its hand signals\n"
    "  --duration S         stop after S seconds from the join (default: no limit; also\n"
    "                       in a window)\n"
    "  --events FILE|-      write every session event as a JSON line\n"
    "  --csv FILE|-         write the interpolated state as CSV (crane-sim columns + mono_s)\n"
    "  --rate HZ            CSV rows per second (default 10)\n"
    "  --linger S           keep running S seconds after the task completes (default 0)\n"
    "  --delay S            minimum interpolation delay (default 0.1)\n"
    "  --time-scale N       the session runs N times faster than real time (crane-server\n"
    "                       --time-scale N; default 1): the clock, the input rate and\n"
    "                       --duration, --linger and --rate go by session time\n"
    "  --quiet              no progress messages on stderr\n"
    "Windowed mode (keys: docs/operating.md, F1 in the window):\n"
    "  --camera NAME        start with this camera: cab, cab:CRANE, a vantage point id,\n"
    "                       free, follow (default: the role's)\n"
    "  --fullscreen         fullscreen on the primary monitor\n"
    "  --size WxH           window size (default 1280x720)\n"
    "  --msaa N             multisample anti-aliasing samples, 0 off (default 4 on a\n"
    "                       hardware renderer, off on a software one such as llvmpipe)\n"
    "  --screenshot FILE.png write a PNG (and FILE.png.json) after --after seconds, then exit\n"
    "  --after S            seconds of session before the screenshot (default 3)\n"
    "  --gamepad FILE       gamepad mapping (default data/input/gamepad.json if present)\n"
    "  --mute               no sound (alarms, horn, motors, radio click)\n"
    "  --help               this text\n"
    "\n"
    "Exit status: 0 done (task complete, duration or script over), 1 runtime failure,\n"
    "2 bad usage, 3 rejected by the server, 4 timeout (joining: nothing heard for 5 s or no\n"
    "welcome within 30 s; joined: no snapshot for 5 s), 5 connection closed by the server.\n";

static int parse_seconds(const char *opt, const char *text, double lo, double hi, double *out)
{
    char *end = NULL;
    errno = 0;
    double v = strtod(text, &end);
    if (end == text || *end != '\0' || errno == ERANGE || !isfinite(v) || v < lo || v > hi) {
        fprintf(stderr, "crane-client: %s: '%s' is not a number in [%g, %g]\n", opt, text, lo, hi);
        return -1;
    }
    *out = v;
    return 0;
}

/* HOST, HOST:PORT; an IPv6 address (two colons or brackets) is refused. */
static int parse_connect(const char *text, app_options *o)
{
    const char *host = text, *port = NULL;
    size_t hl = strlen(text);
    if (text[0] == '[' || (strchr(text, ':') && strchr(text, ':') != strrchr(text, ':'))) {
        fprintf(stderr,
                "crane-client: --connect '%s': an IPv6 address; ENet 1.3 speaks IPv4 only (use "
                "an IPv4 address or a host name that has one)\n",
                text);
        return -1;
    }
    const char *colon = strchr(text, ':');
    if (colon) {
        hl = (size_t)(colon - text);
        port = colon + 1;
    }
    if (hl == 0 || hl >= sizeof o->host_buf) {
        fprintf(stderr, "crane-client: --connect '%s': bad host\n", text);
        return -1;
    }
    memcpy(o->host_buf, host, hl);
    o->host_buf[hl] = '\0';
    o->host = o->host_buf;
    o->port = PROTO_DEFAULT_PORT;
    if (port) {
        char *end = NULL;
        long p = strtol(port, &end, 10);
        if (end == port || *end != '\0' || p < 1 || p > 65535) {
            fprintf(stderr, "crane-client: --connect '%s': bad port\n", text);
            return -1;
        }
        o->port = (uint16_t)p;
    }
    return 0;
}

enum {
    OPT_HEADLESS = 256, /* above every char, so getopt_long's optopt tells them apart */
    OPT_QUIET,
    OPT_CONNECT,
    OPT_CODE,
    OPT_NAME,
    OPT_SCRIPT,
    OPT_EVENTS,
    OPT_CSV,
    OPT_DURATION,
    OPT_RATE,
    OPT_LINGER,
    OPT_FULLSCREEN,
    OPT_MSAA,
    OPT_CAMERA,
    OPT_SCREENSHOT,
    OPT_GAMEPAD,
    OPT_AFTER,
    OPT_SIZE,
    OPT_DELAY,
    OPT_MUTE,
    OPT_TIME_SCALE,
};

static const struct option long_options[] = {
    {"help", no_argument, NULL, 'h'},
    {"headless", no_argument, NULL, OPT_HEADLESS},
    {"quiet", no_argument, NULL, OPT_QUIET},
    {"connect", required_argument, NULL, OPT_CONNECT},
    {"code", required_argument, NULL, OPT_CODE},
    {"name", required_argument, NULL, OPT_NAME},
    {"script", required_argument, NULL, OPT_SCRIPT},
    {"events", required_argument, NULL, OPT_EVENTS},
    {"csv", required_argument, NULL, OPT_CSV},
    {"duration", required_argument, NULL, OPT_DURATION},
    {"rate", required_argument, NULL, OPT_RATE},
    {"linger", required_argument, NULL, OPT_LINGER},
    {"fullscreen", no_argument, NULL, OPT_FULLSCREEN},
    {"msaa", required_argument, NULL, OPT_MSAA},
    {"camera", required_argument, NULL, OPT_CAMERA},
    {"screenshot", required_argument, NULL, OPT_SCREENSHOT},
    {"gamepad", required_argument, NULL, OPT_GAMEPAD},
    {"after", required_argument, NULL, OPT_AFTER},
    {"size", required_argument, NULL, OPT_SIZE},
    {"delay", required_argument, NULL, OPT_DELAY},
    {"mute", no_argument, NULL, OPT_MUTE},
    {"time-scale", required_argument, NULL, OPT_TIME_SCALE},
    {NULL, 0, NULL, 0},
};

/* The options that only fill a field of app_options: a flag (set to 1), a string (the
 * argument, owned by argv) or a number in [lo, hi] (parse_seconds()). */
enum { FIELD_FLAG, FIELD_STRING, FIELD_NUMBER };

typedef struct {
    int opt, kind;
    size_t offset; /* of the int, const char * or double in app_options */
    double lo, hi;
} field_option;

#define FLAG(o, f)                                                                                 \
    {                                                                                              \
        .opt = (o), .kind = FIELD_FLAG, .offset = offsetof(app_options, f)                         \
    }
#define STRING(o, f)                                                                               \
    {                                                                                              \
        .opt = (o), .kind = FIELD_STRING, .offset = offsetof(app_options, f)                       \
    }
#define NUMBER(o, f, l, h)                                                                         \
    {                                                                                              \
        .opt = (o), .kind = FIELD_NUMBER, .offset = offsetof(app_options, f), .lo = (l), .hi = (h) \
    }

static const field_option field_options[] = {
    FLAG(OPT_HEADLESS, headless),
    FLAG(OPT_QUIET, quiet),
    FLAG(OPT_FULLSCREEN, fullscreen),
    FLAG(OPT_MUTE, mute),
    STRING(OPT_NAME, name),
    STRING(OPT_SCRIPT, script_path),
    STRING(OPT_EVENTS, events_path),
    STRING(OPT_CSV, csv_path),
    STRING(OPT_CAMERA, camera),
    STRING(OPT_SCREENSHOT, screenshot_path),
    STRING(OPT_GAMEPAD, gamepad_path),
    NUMBER(OPT_DURATION, duration_s, 1e-3, 1e7),
    NUMBER(OPT_RATE, rate_hz, 0.01, 1000),
    NUMBER(OPT_LINGER, linger_s, 0, 3600),
    NUMBER(OPT_AFTER, after_s, 0, 3600),
    NUMBER(OPT_DELAY, delay_s, 0.001, 5),
    NUMBER(OPT_TIME_SCALE, time_scale, 0.1, 64),
};

#undef FLAG
#undef STRING
#undef NUMBER

/* The field option c, or NULL when c needs more than a field. */
static const field_option *field_option_of(int c)
{
    for (size_t i = 0; i < sizeof field_options / sizeof field_options[0]; i++)
        if (field_options[i].opt == c)
            return &field_options[i];
    return NULL;
}

/* 0, or -1 after the message. */
static int set_field(app_options *o, const field_option *fo, const char *v)
{
    char *field = (char *)o + fo->offset;
    switch (fo->kind) {
    case FIELD_FLAG:
        *(int *)(void *)field = 1;
        return 0;
    case FIELD_STRING:
        *(const char **)(void *)field = v;
        return 0;
    default: {
        char name[40] = "--?";
        for (const struct option *lo = long_options; lo->name; lo++)
            if (lo->val == fo->opt)
                snprintf(name, sizeof name, "--%s", lo->name);
        return parse_seconds(name, v, fo->lo, fo->hi, (double *)(void *)field);
    }
    }
}

/* An option that is more than a field. 0, 1 after --help, -1 on a usage error. */
static int apply_option(app_options *o, int c, const char *v, char **argv)
{
    double n = 0;
    switch (c) {
    case 'h':
        fputs(usage_text, stdout);
        return 1;
    case OPT_CONNECT:
        return parse_connect(v, o) ? -1 : 0;
    case OPT_CODE:
        o->code = v;
        if (strlen(o->code) > PROTO_CODE_LEN) {
            fprintf(stderr, "crane-client: --code: at most %d characters\n", PROTO_CODE_LEN);
            return -1;
        }
        return 0;
    case OPT_MSAA:
        if (parse_seconds("--msaa", v, 0, 16, &n))
            return -1;
        o->msaa = n == 0 ? -1 : (int)n;
        return 0;
    case OPT_SIZE: {
        int w = 0, h = 0;
        char tail = 0;
        if (sscanf(v, "%dx%d%c", &w, &h, &tail) != 2 || w < 64 || h < 64 || w > 8192 || h > 8192) {
            fprintf(stderr, "crane-client: --size '%s': expected WxH, e.g. 1280x720\n", v);
            return -1;
        }
        o->width = w;
        o->height = h;
        return 0;
    }
    default: {
        char msg[160];
        sim_option_error(msg, sizeof msg, "crane-client", long_options, c, optopt,
                         argv[optind - 1]);
        fprintf(stderr, "%s\n", msg);
        return -1;
    }
    }
}

/* Returns 0 to run, 1 after --help, -1 on a usage error. */
static int parse_args(int argc, char **argv, app_options *o)
{
    memset(o, 0, sizeof *o);
    o->rate_hz = 10.0;
    o->after_s = 3.0;
    opterr = 0; /* the messages are ours, in the format of the others */
    int c;
    while ((c = getopt_long(argc, argv, ":h", long_options, NULL)) != -1) {
        const field_option *fo = field_option_of(c);
        int r = fo ? set_field(o, fo, optarg) : apply_option(o, c, optarg, argv);
        if (r != 0)
            return r;
    }
    if (optind < argc) {
        fprintf(stderr, "crane-client: unexpected argument '%s' (see --help)\n", argv[optind]);
        return -1;
    }
    if (o->csv_path && o->events_path && strcmp(o->csv_path, "-") == 0 &&
        strcmp(o->events_path, "-") == 0) {
        fprintf(stderr, "crane-client: only one of --csv and --events can go to stdout\n");
        return -1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    app_options o;
    int r = parse_args(argc, argv, &o);
    if (r > 0)
        return APP_EXIT_OK;
    if (r < 0)
        return APP_EXIT_USAGE;
    if (!o.host || !o.code) {
        fprintf(stderr, "crane-client: --connect HOST[:PORT] and --code CODE are required\n");
        return APP_EXIT_USAGE;
    }
    if (!o.headless) {
#ifdef CRANE_HAVE_GFX
        if (!o.gamepad_path) {
            FILE *f = fopen("data/input/gamepad.json", "rb");
            if (f) {
                fclose(f);
                o.gamepad_path = "data/input/gamepad.json";
            }
        }
        return windowed_run(&o);
#else
        fprintf(stderr, "crane-client: windowed client not built (needs GLFW 3 and libepoxy, "
                        "scripts/deps.sh); use --headless\n");
        return APP_EXIT_USAGE;
#endif
    }
    return headless_run(&o);
}
