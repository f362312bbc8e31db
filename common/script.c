/*
 * script.c: timed input scripts, the human-writable way to drive a world without a person
 * at the levers (crane-sim, headless bot clients, regression tests).
 *
 * script_parse() turns a text into an array of commands, resolving every crane, axis and
 * chart id against the scenario so that a typo is refused before anything runs, with the
 * line it is on. script_play() replays the commands against the simulation clock: it keeps
 * the lever targets and the ramps in the script's playback state and writes the levers and
 * switches of every crane into a world_inputs. Playback never allocates and reads no clock,
 * so the inputs a world sees are a pure function of the script and t. The format is
 * described in docs/script-format.md; the hand-signal names are signals.c's.
 */
#include "sim_local.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

/* A line longer than this is almost certainly not a script (a binary file, a CSV). */
#define SCRIPT_MAX_LINE 1024
/* The longest command (wind with gusts) has 6 words after the time. */
#define SCRIPT_MAX_TOKENS 8
/* Faster than any wind a crane would be operated in by a factor of five; refusing more
 * catches unit mistakes (km/h, knots x 10) without limiting real training scenarios. */
#define SCRIPT_MAX_WIND_MPS 100.0

/* ------------------------------------------------------------------------------------------
 * Parsing
 */
typedef struct {
    const char *name;
    const scenario *s;
    char *err;
    size_t errlen;
    int line;
    int ntok;
    char *tok[SCRIPT_MAX_TOKENS];
} parse_ctx;

#if defined(__GNUC__) || defined(__clang__)
#define SCRIPT_PRINTF(a, b) __attribute__((format(printf, a, b)))
#else
#define SCRIPT_PRINTF(a, b)
#endif

/* Writes "name:LINE: message" into the caller's buffer and returns SIM_ESCRIPT. */
static int fail(parse_ctx *p, const char *fmt, ...) SCRIPT_PRINTF(2, 3);
static int fail(parse_ctx *p, const char *fmt, ...)
{
    if (p->err && p->errlen > 0) {
        int n = snprintf(p->err, p->errlen, "%s:%d: ", p->name, p->line);
        if (n >= 0 && (size_t)n < p->errlen) {
            va_list ap;
            va_start(ap, fmt);
            vsnprintf(p->err + n, p->errlen - (size_t)n, fmt, ap);
            va_end(ap);
        }
    }
    return SIM_ESCRIPT;
}

/* Strict decimal number: [+-]digits[.digits][(e|E)[+-]digits]. strtod alone would also
 * take hex floats, "nan", "infinity" and a locale's decimal comma. */
static int is_decimal(const char *s)
{
    int digits = 0;
    if (*s == '+' || *s == '-')
        s++;
    while (*s >= '0' && *s <= '9')
        s++, digits++;
    if (*s == '.') {
        s++;
        while (*s >= '0' && *s <= '9')
            s++, digits++;
    }
    if (!digits)
        return 0;
    if (*s == 'e' || *s == 'E') {
        s++;
        if (*s == '+' || *s == '-')
            s++;
        if (!(*s >= '0' && *s <= '9'))
            return 0;
        while (*s >= '0' && *s <= '9')
            s++;
    }
    return *s == '\0';
}

static int looks_non_finite(const char *s)
{
    if (*s == '+' || *s == '-')
        s++;
    char w[4] = {0};
    for (int i = 0; i < 3 && s[i]; i++)
        w[i] = (char)(s[i] | 0x20); /* ASCII lower case */
    return strcmp(w, "nan") == 0 || strcmp(w, "inf") == 0;
}

static int parse_number(parse_ctx *p, const char *tok, const char *what, double *out)
{
    if (looks_non_finite(tok))
        return fail(p, "%s '%.40s' is not a finite number", what, tok);
    if (!is_decimal(tok))
        return fail(p, "%s '%.40s' is not a number", what, tok);
    double v = strtod(tok, NULL);
    if (!isfinite(v))
        return fail(p, "%s '%.40s' is out of range", what, tok);
    *out = v;
    return 0;
}

/* Appends "a, b, c" of the ids to buf, shortened with "..." when it does not fit. */
static void list_ids(char *buf, size_t n, const char *(*id_of)(const void *, int), const void *obj,
                     int count)
{
    size_t used = 0;
    buf[0] = '\0';
    for (int i = 0; i < count; i++) {
        const char *id = id_of(obj, i);
        size_t l = strlen(id);
        if (used + l + 6 >= n) {
            if (used + 4 < n)
                memcpy(buf + used, "...", 4);
            return;
        }
        if (i > 0) {
            memcpy(buf + used, ", ", 2);
            used += 2;
        }
        memcpy(buf + used, id, l + 1);
        used += l;
    }
}

static const char *crane_id_of(const void *obj, int i)
{
    return ((const scenario *)obj)->cranes[i].id;
}
static const char *axis_id_of(const void *obj, int i)
{
    return ((const crane_def *)obj)->axes[i].id;
}
static const char *chart_id_of(const void *obj, int i)
{
    return ((const crane_def *)obj)->charts[i].id;
}

static int resolve_crane(parse_ctx *p, const char *id, int *out)
{
    int c = scenario_find_crane(p->s, id);
    if (c < 0) {
        char known[160];
        list_ids(known, sizeof known, crane_id_of, p->s, p->s->n_cranes);
        return fail(p, "unknown crane '%.40s' (the scenario has: %s)", id,
                    p->s->n_cranes ? known : "no cranes");
    }
    *out = c;
    return 0;
}

static int resolve_axis(parse_ctx *p, int c, const char *id, int *out)
{
    const crane_def *cd = &p->s->cranes[c];
    int a = scenario_find_axis(cd, id);
    if (a < 0) {
        char known[160];
        list_ids(known, sizeof known, axis_id_of, cd, cd->n_axes);
        return fail(p, "unknown axis '%.40s' on crane '%s' (axes: %s)", id, cd->id,
                    cd->n_axes ? known : "none");
    }
    *out = a;
    return 0;
}

static int expect_args(parse_ctx *p, int min, int max, const char *usage)
{
    int nargs = p->ntok - 2; /* time and command word */
    if (nargs < min || nargs > max)
        return fail(p, "'%s' takes %s, got %d argument%s", p->tok[1], usage, nargs,
                    nargs == 1 ? "" : "s");
    return 0;
}

static int parse_on_off(parse_ctx *p, const char *tok, int *out)
{
    if (strcmp(tok, "on") == 0)
        *out = 1;
    else if (strcmp(tok, "off") == 0)
        *out = 0;
    else
        return fail(p, "expected 'on' or 'off', got '%.40s'", tok);
    return 0;
}

static int parse_lever_value(parse_ctx *p, const char *tok, double *out)
{
    int rc = parse_number(p, tok, "lever value", out);
    if (rc)
        return rc;
    if (*out < -1.0 || *out > 1.0)
        return fail(p, "lever value %.40s is outside [-1, 1]", tok);
    return 0;
}

/* The switches a script can set, their states and the bits of each state (sim.h). */
typedef struct {
    const char *name;
    uint32_t mask;
    const char *states[3]; /* state k sets bits k << shift of mask */
    int shift;
} switch_kind;

static const switch_kind SWITCHES[] = {
    {"halt", SIM_SW_HALT, {"off", "on", NULL}, 0},
    {"lmi_bypass", SIM_SW_LMI_BYPASS, {"off", "on", NULL}, 1},
    {"heave", SIM_SW_HEAVE_MASK, {"off", "crane", "winch"}, SIM_SW_HEAVE_SHIFT},
    {"config", SIM_SW_CONFIG_ALT, {"base", "alt", NULL}, 4},
    {"hoist_fast", SIM_SW_HOIST_FAST, {"off", "on", NULL}, 5},
    {"horn", SIM_SW_HORN, {"off", "on", NULL}, 6},
};
#define N_SWITCHES (int)(sizeof SWITCHES / sizeof SWITCHES[0])

static const switch_kind *switch_find(const char *word)
{
    for (int i = 0; i < N_SWITCHES; i++)
        if (strcmp(word, SWITCHES[i].name) == 0)
            return &SWITCHES[i];
    return NULL;
}

/* A switch command's state: on/off for the two-state ones, the state's name otherwise. */
static int parse_switch_state(parse_ctx *p, const switch_kind *k, const char *tok, int *out)
{
    if (!k->states[2] && strcmp(k->states[0], "off") == 0)
        return parse_on_off(p, tok, out);
    for (int i = 0; i < 3 && k->states[i]; i++)
        if (strcmp(tok, k->states[i]) == 0) {
            *out = i;
            return 0;
        }
    return fail(p, "switch %s takes %s|%s%s%s, got '%.40s'", k->name, k->states[0], k->states[1],
                k->states[2] ? "|" : "", k->states[2] ? k->states[2] : "", tok);
}

/* Fills cmd from the tokens of one line (time already parsed into cmd->t). */
static int parse_instructor(parse_ctx *p, const char *verb, char *const *a, script_cmd *cmd);

static int parse_command(parse_ctx *p, script_cmd *cmd)
{
    const char *verb = p->tok[1];
    char **a = p->tok + 2;
    int rc;

    cmd->crane = -1;
    cmd->axis = -1;

    if (strcmp(verb, "lever") == 0 || strcmp(verb, "ramp") == 0) {
        int ramp = verb[0] == 'r';
        cmd->kind = ramp ? SCMD_RAMP : SCMD_LEVER;
        rc = ramp ? expect_args(p, 4, 4, "<crane> <axis> <value> <duration_s>")
                  : expect_args(p, 3, 3, "<crane> <axis> <value>");
        if (rc || (rc = resolve_crane(p, a[0], &cmd->crane)) ||
            (rc = resolve_axis(p, cmd->crane, a[1], &cmd->axis)) ||
            (rc = parse_lever_value(p, a[2], &cmd->value)))
            return rc;
        if (ramp) {
            if ((rc = parse_number(p, a[3], "ramp duration", &cmd->duration)))
                return rc;
            if (cmd->duration < 0)
                return fail(p, "ramp duration %.40s is negative", a[3]);
        }
        return 0;
    }
    if (strcmp(verb, "switch") == 0) {
        cmd->kind = SCMD_SWITCH;
        if ((rc = expect_args(p, 3, 3, "<crane> <switch> <state>")) ||
            (rc = resolve_crane(p, a[0], &cmd->crane)))
            return rc;
        const switch_kind *k = switch_find(a[1]);
        if (!k)
            return fail(p,
                        "unknown switch '%.40s' (switches: halt, lmi_bypass, heave, config, "
                        "hoist_fast, horn)",
                        a[1]);
        sim_strlcpy(cmd->word, a[1], sizeof cmd->word);
        return parse_switch_state(p, k, a[2], &cmd->on);
    }
    if (strcmp(verb, "wind") == 0) {
        cmd->kind = SCMD_WIND;
        double deg;
        if ((rc = expect_args(p, 2, 4, "<speed_mps> <direction_deg> [gust_amp_mps gust_period_s]")))
            return rc;
        if (p->ntok == 5)
            return fail(p, "a wind gust needs both an amplitude and a period");
        if ((rc = parse_number(p, a[0], "wind speed", &cmd->wind[0])) ||
            (rc = parse_number(p, a[1], "wind direction", &deg)))
            return rc;
        if (cmd->wind[0] < 0 || cmd->wind[0] > SCRIPT_MAX_WIND_MPS)
            return fail(p, "wind speed %.40s m/s is outside [0, %g]", a[0], SCRIPT_MAX_WIND_MPS);
        cmd->wind[1] = deg * SIM_DEG;
        if (p->ntok == 6) {
            if ((rc = parse_number(p, a[2], "gust amplitude", &cmd->wind[2])) ||
                (rc = parse_number(p, a[3], "gust period", &cmd->wind[3])))
                return rc;
            if (cmd->wind[2] < 0 || cmd->wind[2] > SCRIPT_MAX_WIND_MPS)
                return fail(p, "gust amplitude %.40s m/s is outside [0, %g]", a[2],
                            SCRIPT_MAX_WIND_MPS);
            if (!(cmd->wind[3] > 0))
                return fail(p, "gust period %.40s s must be positive", a[3]);
        }
        return 0;
    }
    if (strcmp(verb, "heave_comp") == 0) {
        cmd->kind = SCMD_HEAVE_COMP;
        if ((rc = expect_args(p, 1, 2, "<off|crane|winch> [lag_s]")))
            return rc;
        if (strcmp(a[0], "off") == 0)
            cmd->on = HEAVE_COMP_OFF;
        else if (strcmp(a[0], "crane") == 0)
            cmd->on = HEAVE_COMP_CRANE;
        else if (strcmp(a[0], "winch") == 0)
            cmd->on = HEAVE_COMP_WINCH;
        else
            return fail(p, "unknown heave compensation mode '%.40s' (modes: off, crane, winch)",
                        a[0]);
        sim_strlcpy(cmd->word, a[0], sizeof cmd->word);
        cmd->value = p->s->winch_comp_lag_s;
        if (p->ntok == 4) {
            if ((rc = parse_number(p, a[1], "heave compensation lag", &cmd->value)))
                return rc;
            if (cmd->value < 0)
                return fail(p, "heave compensation lag %.40s s is negative", a[1]);
        }
        return 0;
    }
    if (strcmp(verb, "chart") == 0) {
        cmd->kind = SCMD_CHART;
        if ((rc = expect_args(p, 2, 2, "<crane> <chart-id>")) ||
            (rc = resolve_crane(p, a[0], &cmd->crane)))
            return rc;
        const crane_def *cd = &p->s->cranes[cmd->crane];
        for (int k = 0; k < cd->n_charts; k++)
            if (strcmp(cd->charts[k].id, a[1]) == 0)
                cmd->axis = k; /* for SCMD_CHART, axis holds the chart index */
        if (cmd->axis < 0) {
            char known[160];
            list_ids(known, sizeof known, chart_id_of, cd, cd->n_charts);
            return fail(p, "unknown chart '%.40s' on crane '%s' (charts: %s)", a[1], cd->id,
                        cd->n_charts ? known : "none");
        }
        sim_strlcpy(cmd->word, a[1], sizeof cmd->word);
        return 0;
    }
    if (strcmp(verb, "signal") == 0) {
        cmd->kind = SCMD_SIGNAL;
        if ((rc = expect_args(p, 1, 4, "<NAME> [MOVE_SLOWLY] [to <crane>]")))
            return rc;
        /* "to <crane>" last: a signal to one crane (a lift director's in a tandem lift). */
        int nw = p->ntok - 2;
        if (nw >= 3 && strcmp(a[nw - 2], "to") == 0) {
            if ((rc = resolve_crane(p, a[nw - 1], &cmd->crane)))
                return rc;
            nw -= 2;
        } else if (nw >= 3) {
            return fail(p, "expected 'to <crane>' at the end of the signal, got '%.40s %.40s'",
                        a[nw - 2], a[nw - 1]);
        }
        int sig = sim_signal_find(a[0]);
        if (sig < 0)
            return fail(p,
                        "unknown hand signal '%.40s' (see docs/script-format.md for the "
                        "OSHA Appendix A names, e.g. HOIST, LOWER, STOP)",
                        a[0]);
        if (sig == SIG_MOVE_SLOWLY)
            return fail(p, "MOVE_SLOWLY modifies a motion signal: write e.g. "
                           "'signal HOIST MOVE_SLOWLY'");
        if (nw == 2) {
            if (strcmp(a[1], "MOVE_SLOWLY") != 0)
                return fail(p, "expected MOVE_SLOWLY after %s, got '%.40s'", a[0], a[1]);
            if (!sim_signal_is_motion(sig))
                return fail(p, "MOVE_SLOWLY cannot modify %s, only a motion signal", a[0]);
            cmd->on = 1;
        }
        cmd->axis = sig;
        sim_strlcpy(cmd->word, a[0], sizeof cmd->word);
        return 0;
    }
    if (strcmp(verb, "end") == 0) {
        cmd->kind = SCMD_END;
        return expect_args(p, 0, 0, "no arguments");
    }
    return parse_instructor(p, verb, a, cmd);
}

/* The fault names of the instructor's `fault` line (the wire's numbers are protocol.h's;
 * the client maps the names). */
static const char *const FAULT_NAMES[] = {"hoist_brake", "slew_jam",   "lmi_fail",  "lmi_drift",
                                          "signal_drop", "slew_brake", "clear",     NULL};

/* The instructor's and the admin's lines (docs/script-format.md, "Instructor lines"). */
static int parse_instructor(parse_ctx *p, const char *verb, char *const *a, script_cmd *cmd)
{
    int rc;
    if (strcmp(verb, "turbulence") == 0) {
        cmd->kind = SCMD_TURBULENCE;
        if ((rc = expect_args(p, 1, 3, "<sigma_mps> [length_m [seed]]")) ||
            (rc = parse_number(p, a[0], "turbulence sigma", &cmd->wind[0])))
            return rc;
        if (!(cmd->wind[0] >= 0 && cmd->wind[0] <= 30))
            return fail(p, "turbulence sigma %.40s m/s is outside [0, 30]", a[0]);
        if (p->ntok >= 4) {
            if ((rc = parse_number(p, a[1], "turbulence length scale", &cmd->wind[1])))
                return rc;
            if (!(cmd->wind[1] >= 1 && cmd->wind[1] <= 10000))
                return fail(p, "turbulence length scale %.40s m is outside [1, 10000]", a[1]);
        }
        if (p->ntok == 5) {
            if ((rc = parse_number(p, a[2], "turbulence seed", &cmd->wind[2])))
                return rc;
            if (!(cmd->wind[2] >= 0 && cmd->wind[2] <= 4294967295.0) ||
                cmd->wind[2] != floor(cmd->wind[2]))
                return fail(p, "turbulence seed %.40s is not a whole number in [0, 2^32)", a[2]);
        }
        return 0;
    }
    if (strcmp(verb, "gust") == 0) {
        cmd->kind = SCMD_GUST;
        if ((rc = expect_args(p, 3, 3, "<peak_mps> <rise_s> <duration_s>")) ||
            (rc = parse_number(p, a[0], "gust peak", &cmd->wind[0])) ||
            (rc = parse_number(p, a[1], "gust rise time", &cmd->wind[1])) ||
            (rc = parse_number(p, a[2], "gust duration", &cmd->wind[2])))
            return rc;
        if (!(fabs(cmd->wind[0]) <= SCRIPT_MAX_WIND_MPS))
            return fail(p, "gust peak %.40s m/s is outside [-%g, %g]", a[0], SCRIPT_MAX_WIND_MPS,
                        SCRIPT_MAX_WIND_MPS);
        if (!(cmd->wind[2] > 0 && cmd->wind[2] <= 3600))
            return fail(p, "gust duration %.40s s is outside (0, 3600]", a[2]);
        if (!(cmd->wind[1] >= 0 && cmd->wind[1] <= 0.5 * cmd->wind[2]))
            return fail(p, "gust rise time %.40s s is outside [0, half the duration]", a[1]);
        return 0;
    }
    if (strcmp(verb, "fault") == 0) {
        cmd->kind = SCMD_FAULT;
        /* A trailing "announced": the crew is told (the default hides it from them). */
        if (p->ntok >= 5 && strcmp(p->tok[p->ntok - 1], "announced") == 0) {
            cmd->on = 1;
            p->ntok--;
        }
        if ((rc = expect_args(p, 2, 3, "<crane|all> <fault> [percent] [announced]")))
            return rc;
        if (strcmp(a[0], "all") == 0)
            cmd->crane = -1;
        else if ((rc = resolve_crane(p, a[0], &cmd->crane)))
            return rc;
        int k = 0;
        while (FAULT_NAMES[k] && strcmp(FAULT_NAMES[k], a[1]) != 0)
            k++;
        if (!FAULT_NAMES[k])
            return fail(p,
                        "unknown fault '%.40s' (faults: hoist_brake, slew_jam, lmi_fail, "
                        "lmi_drift, signal_drop, slew_brake, clear)",
                        a[1]);
        sim_strlcpy(cmd->word, a[1], sizeof cmd->word);
        int drift = strcmp(a[1], "lmi_drift") == 0;
        if (drift != (p->ntok == 5))
            return fail(p, drift ? "lmi_drift needs the sensor's error in percent"
                                 : "only lmi_drift takes a percent");
        if (drift) {
            if ((rc = parse_number(p, a[2], "LMI drift", &cmd->value)))
                return rc;
            if (!(cmd->value >= -90 && cmd->value <= 900))
                return fail(p, "LMI drift %.40s %% is outside [-90, 900]", a[2]);
        }
        return 0;
    }
    if (strcmp(verb, "pause") == 0 || strcmp(verb, "resume") == 0 || strcmp(verb, "reset") == 0) {
        cmd->kind = strcmp(verb, "pause") == 0    ? SCMD_PAUSE
                    : strcmp(verb, "resume") == 0 ? SCMD_RESUME
                                                  : SCMD_RESET;
        return expect_args(p, 0, 0, "no arguments");
    }
    if (strcmp(verb, "open") == 0) {
        cmd->kind = SCMD_OPEN;
        if ((rc = expect_args(p, 1, 1, "<scenario-file>")))
            return rc;
        if (strlen(a[0]) >= sizeof cmd->word || strchr(a[0], '/'))
            return fail(p, "'%.40s' is not a library file name (no '/', at most %d characters)",
                        a[0], (int)sizeof cmd->word - 1);
        sim_strlcpy(cmd->word, a[0], sizeof cmd->word);
        return 0;
    }
    if (strcmp(verb, "end_session") == 0) {
        cmd->kind = SCMD_END_SESSION;
        if ((rc = expect_args(p, 0, 1, "[<session-id>]")))
            return rc;
        if (p->ntok == 3) {
            if ((rc = parse_number(p, a[0], "session id", &cmd->value)))
                return rc;
            if (!(cmd->value >= 1 && cmd->value <= 4294967295.0) ||
                cmd->value != floor(cmd->value))
                return fail(p, "session id %.40s is not a whole number >= 1", a[0]);
        }
        return 0;
    }
    return fail(p,
                "unknown command '%.40s' (commands: lever, ramp, switch, wind, heave_comp, "
                "chart, signal, turbulence, gust, fault, pause, resume, reset, open, "
                "end_session, end)",
                verb);
}

static int push_cmd(script *sc, const script_cmd *cmd)
{
    if (sc->n == sc->cap) {
        int cap = sc->cap ? sc->cap * 2 : 32;
        if (cap > (int)(SIZE_MAX / sizeof *sc->cmd) || cap < sc->cap)
            return SIM_ENOMEM;
        script_cmd *grown = realloc(sc->cmd, (size_t)cap * sizeof *grown);
        if (!grown)
            return SIM_ENOMEM;
        sc->cmd = grown;
        sc->cap = cap;
    }
    sc->cmd[sc->n++] = *cmd;
    return 0;
}

/* Splits buf in place into p->tok; a '#' ends the line. */
static int tokenize(parse_ctx *p, char *buf)
{
    p->ntok = 0;
    char *s = buf;
    for (;;) {
        while (*s == ' ' || *s == '\t' || *s == '\r' || *s == '\v' || *s == '\f')
            s++;
        if (*s == '\0' || *s == '#')
            return 0;
        if (p->ntok == SCRIPT_MAX_TOKENS)
            return fail(p, "too many words on the line (at most %d)", SCRIPT_MAX_TOKENS);
        p->tok[p->ntok++] = s;
        while (*s && *s != ' ' && *s != '\t' && *s != '\r' && *s != '\v' && *s != '\f' && *s != '#')
            s++;
        if (*s == '#') {
            *s = '\0';
            return 0;
        }
        if (*s)
            *s++ = '\0';
    }
}

int script_parse(script *out, const char *text, size_t len, const char *name, const scenario *s,
                 char *err, size_t errlen)
{
    parse_ctx p = {.name = name ? name : "script", .s = s, .err = err, .errlen = errlen};
    char buf[SCRIPT_MAX_LINE + 1];
    script sc;
    int rc = 0;
    int end_line = 0;
    double last_t = 0;
    int last_line = 0;

    if (err && errlen)
        err[0] = '\0';
    if (!out || !s || (!text && len > 0)) {
        if (err && errlen)
            snprintf(err, errlen, "%s: invalid argument", p.name);
        return SIM_EINVAL;
    }
    memset(&sc, 0, sizeof sc);

    size_t pos = 0;
    while (pos < len && rc == 0) {
        size_t start = pos;
        while (pos < len && text[pos] != '\n')
            pos++;
        size_t l = pos - start;
        pos++; /* past the newline */
        p.line++;

        if (l > SCRIPT_MAX_LINE) {
            rc = fail(&p, "line is longer than %d characters", SCRIPT_MAX_LINE);
            break;
        }
        memcpy(buf, text + start, l);
        buf[l] = '\0';
        if (memchr(buf, '\0', l)) {
            rc = fail(&p, "NUL byte in the line (is this a text file?)");
            break;
        }
        if ((rc = tokenize(&p, buf)))
            break;
        if (p.ntok == 0)
            continue;

        script_cmd cmd;
        memset(&cmd, 0, sizeof cmd);
        cmd.line = p.line;
        if (end_line) {
            rc = fail(&p, "command after 'end' (line %d)", end_line);
            break;
        }
        if (p.ntok < 2) {
            rc = fail(&p, "expected '<time> <command> ...', got only '%.40s'", p.tok[0]);
            break;
        }
        if ((rc = parse_number(&p, p.tok[0], "time", &cmd.t)))
            break;
        if (cmd.t < 0) {
            rc = fail(&p, "time %.40s is negative", p.tok[0]);
            break;
        }
        if (last_line && cmd.t < last_t) {
            rc = fail(&p, "time %.9g is earlier than %.9g on line %d (times must ascend)", cmd.t,
                      last_t, last_line);
            break;
        }
        if ((rc = parse_command(&p, &cmd)))
            break;
        if (push_cmd(&sc, &cmd)) {
            rc = SIM_ENOMEM;
            if (err && errlen)
                snprintf(err, errlen, "%s:%d: out of memory", p.name, p.line);
            break;
        }
        last_t = cmd.t;
        last_line = p.line;
        if (cmd.kind == SCMD_END)
            end_line = p.line;
    }
    if (rc) {
        free(sc.cmd);
        return rc;
    }
    for (int c = 0; c < s->n_cranes && c < SIM_MAX_CRANES; c++)
        sc.switches0[c] = script_initial_switches(s, c);
    memcpy(sc.switches, sc.switches0, sizeof sc.switches);
    *out = sc;
    return 0;
}

uint32_t script_initial_switches(const scenario *s, int crane)
{
    if (!s || crane < 0 || crane >= s->n_cranes)
        return 0;
    uint32_t sw = ((uint32_t)s->heave_comp << SIM_SW_HEAVE_SHIFT) & SIM_SW_HEAVE_MASK;
    if (s->cranes[crane].chart == 1)
        sw |= SIM_SW_CONFIG_ALT;
    return sw;
}

void script_free(script *sc)
{
    if (!sc)
        return;
    free(sc->cmd);
    memset(sc, 0, sizeof *sc);
}

/* ------------------------------------------------------------------------------------------
 * Playback
 */

/* Lever value of (c, a) at time t from the playback state. Written so that a NaN t gives
 * the ramp's start value instead of propagating into the world's inputs. */
static double lever_at(const script *sc, int c, int a, double t)
{
    double from = sc->lever_from[c][a], to = sc->lever_to[c][a], d = sc->ramp_dur[c][a];
    if (!(d > 0))
        return to;
    double f = (t - sc->ramp_t0[c][a]) / d;
    if (!(f > 0))
        return from;
    if (!(f < 1))
        return to;
    return from + (to - from) * f;
}

static void rewind_playback(script *sc)
{
    sc->next = 0;
    sc->ended = 0;
    memset(sc->lever_from, 0, sizeof sc->lever_from);
    memset(sc->lever_to, 0, sizeof sc->lever_to);
    memset(sc->ramp_t0, 0, sizeof sc->ramp_t0);
    memset(sc->ramp_dur, 0, sizeof sc->ramp_dur);
    memcpy(sc->switches, sc->switches0, sizeof sc->switches);
}

int script_play(script *sc, double t, world_inputs *in, world *w, script_cmd *signals,
                int max_signals)
{
    int reached = 0;
    if (!sc)
        return 0;
    if (sc->next > 0 && sc->next <= sc->n && sc->cmd[sc->next - 1].t > t)
        rewind_playback(sc);

    while (sc->next < sc->n && sc->cmd[sc->next].t <= t) {
        const script_cmd *cmd = &sc->cmd[sc->next++];
        int c = cmd->crane, a = cmd->axis;
        switch (cmd->kind) {
        case SCMD_LEVER:
            sc->lever_from[c][a] = sc->lever_to[c][a] = cmd->value;
            sc->ramp_t0[c][a] = cmd->t;
            sc->ramp_dur[c][a] = 0;
            break;
        case SCMD_RAMP:
            /* A ramp starts from wherever the lever is at the ramp's own time, which may be
             * the middle of an earlier ramp: evaluated at cmd->t, not at t, so the result
             * does not depend on how often play is called. */
            sc->lever_from[c][a] = lever_at(sc, c, a, cmd->t);
            sc->lever_to[c][a] = cmd->value;
            sc->ramp_t0[c][a] = cmd->t;
            sc->ramp_dur[c][a] = cmd->duration;
            break;
        case SCMD_SWITCH: {
            const switch_kind *k = switch_find(cmd->word);
            if (k)
                sc->switches[c] =
                    (sc->switches[c] & ~k->mask) | (((uint32_t)cmd->on << k->shift) & k->mask);
            break;
        }
        case SCMD_WIND:
            if (w) {
                wind_def wd = world_get_state(w)->wind;
                wd.speed_mps = cmd->wind[0];
                wd.direction_rad = cmd->wind[1];
                wd.gust_amp_mps = cmd->wind[2];
                wd.gust_period_s = cmd->wind[3];
                world_set_wind(w, &wd);
            }
            break;
        case SCMD_HEAVE_COMP:
            if (w)
                world_set_heave_comp(w, (heave_comp_mode)cmd->on, cmd->value);
            break;
        case SCMD_CHART:
            if (w)
                world_set_chart(w, c, a);
            break;
        case SCMD_SIGNAL:
            if (signals && reached < max_signals)
                signals[reached] = *cmd;
            if (!signals || reached < max_signals)
                reached++;
            break;
        case SCMD_END:
            sc->ended = 1;
            break;
        case SCMD_TURBULENCE:
        case SCMD_GUST:
            if (w) {
                wind_def wd = world_get_state(w)->wind;
                if (cmd->kind == SCMD_TURBULENCE) {
                    wd.turb_sigma_mps = cmd->wind[0];
                    wd.turb_length_m = cmd->wind[1] > 0 ? cmd->wind[1] : WIND_TURB_L_DEFAULT;
                    wd.turb_seed = (uint32_t)cmd->wind[2];
                } else {
                    wd.gust_peak_mps = cmd->wind[0];
                    wd.gust_rise_s = cmd->wind[1];
                    wd.gust_duration_s = cmd->wind[2];
                    wd.gust_start_s = cmd->t;
                }
                world_set_wind(w, &wd);
            }
            break;
        case SCMD_FAULT:
            /* The LMI's sensor is the world's; the other faults act on a server's inputs. */
            if (w && strcmp(cmd->word, "lmi_drift") == 0)
                world_set_lmi_drift(w, c, cmd->value);
            if (w && strcmp(cmd->word, "clear") == 0)
                world_set_lmi_drift(w, c, 0);
            break;
        case SCMD_PAUSE:
        case SCMD_RESUME:
        case SCMD_RESET:
        case SCMD_OPEN:
        case SCMD_END_SESSION:
            break;
        }
    }

    if (in) {
        for (int c = 0; c < SIM_MAX_CRANES; c++) {
            for (int a = 0; a < SIM_MAX_AXES; a++)
                in->crane[c].lever[a] = lever_at(sc, c, a, t);
            in->crane[c].switches = sc->switches[c];
        }
    }
    return reached;
}
