/*
 * main.c: crane-sim, the offline runner. Loads a scenario, plays a timed input script
 * against it as fast as the CPU allows and writes what happened: a CSV time history, the
 * events as JSON lines, a human summary, the final state hash. It is the tool behind
 * `make demo`, the validation tests and anyone rehearsing a lift plan without a server.
 *
 * Everything that touches files lives here and in output.c; the simulation itself is
 * common/, which reads no files but the scenario. Setup allocates (the scenario, the
 * world, the script); the step loop does not. Usage and formats: docs/crane-sim.md.
 */
#define _POSIX_C_SOURCE 200809L /* clock_gettime */

#include "output.h"
#include "protocol.h"
#include "record.h"
#include "replay.h"
#include "sim.h"

#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#ifndef CRANE_BUILD_ID
#define CRANE_BUILD_ID "unknown"
#endif

enum { EXIT_OK = 0, EXIT_RUNTIME = 1, EXIT_BAD_INPUT = 2 };

#define SUMMARY_EVENTS 20
#define SIGNALS_PER_STEP 64

/* The limits of a run, refused before it starts (docs/crane-sim.md). Beyond them a run is a
 * typo rather than a plan, and would overflow the step count or run for days:
 *  - a step of at least 10 us: the world substeps stiff ropes itself, so a finer outer step
 *    buys no accuracy (the scenarios run at 1/120 s);
 *  - at most 30 days of simulated time, longer than any rehearsal or soak run;
 *  - at most 1e9 steps: at the 3 to 5 us a step costs (docs/benchmarks.md) about an hour of
 *    CPU, and 30 days at the default 1/120 s are 3.1e8;
 *  - at most 1e6 CSV rows per simulated second: a row every step even at the finest dt, and
 *    t x rate stays far inside the row counter's int64. */
#define DT_MIN_S 1e-5
#define DURATION_MAX_S (30.0 * 86400.0)
#define STEPS_MAX 1e9
#define RATE_MAX_HZ 1e6

static const char usage_text[] =
    "usage: crane-sim SCENARIO.json [options]\n"
    "Runs a scenario headless, as fast as the CPU allows.\n"
    "\n"
    "  --duration S         simulated time to run (default 60 s, or up to the script's 'end';\n"
    "                       an 'end' before the duration stops the run there; at most 30\n"
    "                       days and 1e9 steps)\n"
    "  --script FILE        timed input script (docs/script-format.md)\n"
    "  --csv FILE|-         write a CSV time history (columns: docs/crane-sim.md)\n"
    "  --rate HZ            CSV rows per simulated second (default 10; 0 = every step;\n"
    "                       at most 1e6)\n"
    "  --events FILE|-      write every event as a JSON line\n"
    "  --set JSONPATH=VALUE override a scenario value, e.g. --set /wind/speed_mps=8 (repeatable)\n"
    "  --dt S               physics step instead of the scenario's dt (1e-5 to 1 s)\n"
    "  --summary            print a human-readable summary at the end\n"
    "  --hash               print the final world hash (16 hex digits)\n"
    "  --record FILE        also write the run as a recording (docs/recording.md)\n"
    "  --keyframe-s S       seconds between a recording's keyframes (default 120)\n"
    "usage: crane-sim --replay FILE [--csv FILE|-] [--events FILE|-] [--rate HZ] [--hash]\n"
    "  --replay FILE        re-simulate a recording (a server's or crane-sim's) instead of a\n"
    "                       scenario; the stored state hashes are checked on the way\n"
    "  --help               this text\n"
    "\n"
    "Exit status: 0 success, 1 runtime failure (non-finite state, write error), 2 bad input.\n";

typedef struct {
    const char *scenario_path;
    const char *script_path;
    const char *csv_path;
    const char *events_path;
    const char *record_path;
    const char *replay_path;
    double keyframe_s;
    double duration, rate, dt;
    int duration_given;
    int summary, hash;
    const char **sets;
    int n_sets;
} options;

/* What --summary reports, gathered during the run in fixed arrays. */
typedef struct {
    vec3 load_start[SIM_MAX_BODIES];
    double load_max_z[SIM_MAX_BODIES];
    double load_path_m[SIM_MAX_BODIES];
    vec3 load_prev[SIM_MAX_BODIES];
    double sway_peak_deg[SIM_MAX_ROPES];
    double sway_peak_t[SIM_MAX_ROPES];
    double cap_peak[SIM_MAX_CRANES];
    double cap_peak_t[SIM_MAX_CRANES];
    int event_count[EV__COUNT];
    int signal_count;
    int n_listed;
    int n_total;
    char listed[SUMMARY_EVENTS][200];
} summary;

/* A number in [lo, hi]; the message names the option and the range in unit. */
static int parse_number(const char *opt, const char *text, double lo, double hi, const char *unit,
                        double *out)
{
    char *end = NULL;
    errno = 0;
    double v = strtod(text, &end);
    if (end == text || *end != '\0' || errno == ERANGE || !isfinite(v)) {
        fprintf(stderr, "crane-sim: %s: '%s' is not a finite number\n", opt, text);
        return -1;
    }
    if (v < lo || v > hi) {
        fprintf(stderr, "crane-sim: %s: '%s' is out of range: %.10g to %.10g %s\n", opt, text, lo,
                hi, unit);
        return -1;
    }
    *out = v;
    return 0;
}

/* A recorded run's environment commands (the script's wind, heave compensation and chart
 * lines act on the world directly) as the recording's world operations. */
static void record_script_ops(rec_writer *rec, const world_state *before, const world_state *after,
                              int n_cranes)
{
    if (memcmp(&before->wind, &after->wind, sizeof after->wind) != 0)
        rec_writer_op(rec, after->tick, &(rec_op){.kind = REC_OP_WIND, .wind = after->wind});
    if (before->heave_comp != after->heave_comp ||
        before->winch_comp_lag_s != after->winch_comp_lag_s)
        rec_writer_op(rec, after->tick,
                      &(rec_op){.kind = REC_OP_HEAVE_COMP,
                                .mode = (int)after->heave_comp,
                                .lag_s = after->winch_comp_lag_s});
    for (int c = 0; c < n_cranes; c++)
        if (before->crane[c].chart != after->crane[c].chart)
            rec_writer_op(
                rec, after->tick,
                &(rec_op){.kind = REC_OP_CHART, .crane = c, .chart = after->crane[c].chart});
    for (int c = 0; c < n_cranes; c++)
        if (before->crane[c].lmi_drift_pct != after->crane[c].lmi_drift_pct)
            rec_writer_op(rec, after->tick,
                          &(rec_op){.kind = REC_OP_LMI_DRIFT,
                                    .crane = c,
                                    .drift_pct = after->crane[c].lmi_drift_pct});
}

enum {
    OPT_DURATION = 256, /* above every char, so getopt_long's optopt tells them apart */
    OPT_SCRIPT,
    OPT_CSV,
    OPT_RATE,
    OPT_EVENTS,
    OPT_SET,
    OPT_DT,
    OPT_SUMMARY,
    OPT_HASH,
    OPT_RECORD,
    OPT_KEYFRAME_S,
    OPT_REPLAY,
};

static const struct option long_options[] = {
    {"help", no_argument, NULL, 'h'},
    {"duration", required_argument, NULL, OPT_DURATION},
    {"script", required_argument, NULL, OPT_SCRIPT},
    {"csv", required_argument, NULL, OPT_CSV},
    {"rate", required_argument, NULL, OPT_RATE},
    {"events", required_argument, NULL, OPT_EVENTS},
    {"set", required_argument, NULL, OPT_SET},
    {"dt", required_argument, NULL, OPT_DT},
    {"summary", no_argument, NULL, OPT_SUMMARY},
    {"hash", no_argument, NULL, OPT_HASH},
    {"record", required_argument, NULL, OPT_RECORD},
    {"keyframe-s", required_argument, NULL, OPT_KEYFRAME_S},
    {"replay", required_argument, NULL, OPT_REPLAY},
    {NULL, 0, NULL, 0},
};

/* Returns 0 to run, 1 after --help, -1 on a usage error. */
static int parse_args(int argc, char **argv, options *o)
{
    *o = (options){.duration = 60.0, .rate = 10.0};
    o->sets = calloc((size_t)argc, sizeof *o->sets);
    if (!o->sets) {
        fprintf(stderr, "crane-sim: out of memory\n");
        return -1;
    }
    opterr = 0; /* the messages are ours, in the format of the others */
    int c;
    while ((c = getopt_long(argc, argv, ":h", long_options, NULL)) != -1) {
        switch (c) {
        case 'h':
            fputs(usage_text, stdout);
            return 1;
        case OPT_SUMMARY:
            o->summary = 1;
            break;
        case OPT_HASH:
            o->hash = 1;
            break;
        case OPT_DURATION:
            if (parse_number("--duration", optarg, 0, DURATION_MAX_S, "s (30 days)", &o->duration))
                return -1;
            o->duration_given = 1;
            if (!(o->duration > 0)) {
                fprintf(stderr, "crane-sim: --duration must be positive\n");
                return -1;
            }
            break;
        case OPT_RATE:
            if (parse_number("--rate", optarg, 0, RATE_MAX_HZ, "Hz", &o->rate))
                return -1;
            break;
        case OPT_DT:
            if (parse_number("--dt", optarg, DT_MIN_S, 1.0, "s", &o->dt))
                return -1;
            break;
        case OPT_RECORD:
            o->record_path = optarg;
            break;
        case OPT_REPLAY:
            o->replay_path = optarg;
            break;
        case OPT_KEYFRAME_S:
            if (parse_number("--keyframe-s", optarg, 0, 86400, "s", &o->keyframe_s))
                return -1;
            if (!(o->keyframe_s > 0)) {
                fprintf(stderr, "crane-sim: --keyframe-s must be positive\n");
                return -1;
            }
            break;
        case OPT_SCRIPT:
            o->script_path = optarg;
            break;
        case OPT_CSV:
            o->csv_path = optarg;
            break;
        case OPT_EVENTS:
            o->events_path = optarg;
            break;
        case OPT_SET:
            if (optarg[0] != '/' || !strchr(optarg, '=')) {
                fprintf(stderr, "crane-sim: --set '%s': expected /json/path=VALUE\n", optarg);
                return -1;
            }
            o->sets[o->n_sets++] = optarg;
            break;
        default: {
            char msg[160];
            sim_option_error(msg, sizeof msg, "crane-sim", long_options, c, optopt,
                             argv[optind - 1]);
            fprintf(stderr, "%s\n", msg);
            return -1;
        }
        }
    }
    /* getopt_long() moved the operands after the options. */
    for (int i = optind; i < argc; i++) {
        if (o->scenario_path) {
            fprintf(stderr, "crane-sim: more than one scenario given ('%s' and '%s')\n",
                    o->scenario_path, argv[i]);
            return -1;
        }
        o->scenario_path = argv[i];
    }
    if (o->replay_path && (o->scenario_path || o->script_path || o->record_path || o->n_sets)) {
        fprintf(stderr, "crane-sim: --replay takes no scenario, --script, --set or --record\n");
        return -1;
    }
    if (!o->scenario_path && !o->replay_path) {
        fprintf(stderr, "crane-sim: no scenario given\n%s", usage_text);
        return -1;
    }
    if (o->csv_path && o->events_path && strcmp(o->csv_path, "-") == 0 &&
        strcmp(o->events_path, "-") == 0) {
        fprintf(stderr, "crane-sim: only one of --csv and --events can go to stdout\n");
        return -1;
    }
    return 0;
}

static FILE *open_output(const char *path, const char *what)
{
    if (strcmp(path, "-") == 0)
        return stdout;
    FILE *f = fopen(path, "w");
    if (!f)
        fprintf(stderr, "crane-sim: cannot write %s '%s': %s\n", what, path, strerror(errno));
    return f;
}

static int close_output(FILE *f, const char *path, const char *what)
{
    if (!f)
        return 0;
    int bad = ferror(f);
    if (f == stdout)
        bad |= fflush(f) != 0;
    else
        bad |= fclose(f) != 0;
    if (bad) {
        fprintf(stderr, "crane-sim: error writing %s '%s': %s\n", what, path,
                errno ? strerror(errno) : "I/O error");
        return -1;
    }
    return 0;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static vec3 rope_end_position(const world *w, const rope_end *e)
{
    if (e->kind == END_TIP)
        return world_tip_position(w, e->a, e->b);
    const body_state *b = &world_get_state(w)->body[e->a];
    return sim_v3add(b->x, sim_qrot(b->q, e->point));
}

/* Returns the name of the first body, rope or crane axis whose state is not finite, or
 * NULL. The world undoes a step whose bodies went non-finite (faults), but it does not look
 * at the ropes' tensions and lengths, nor at the axes. */
static const char *non_finite_part(const world *w, char *buf, size_t n)
{
    const scenario *s = world_scenario(w);
    const world_state *st = world_get_state(w);
    for (int b = 0; b < s->n_bodies; b++) {
        const body_state *bs = &st->body[b];
        if (!(isfinite(bs->x.x) && isfinite(bs->x.y) && isfinite(bs->x.z) && isfinite(bs->v.x) &&
              isfinite(bs->v.y) && isfinite(bs->v.z))) {
            snprintf(buf, n, "body '%s'", s->bodies[b].id);
            return buf;
        }
    }
    for (int r = 0; r < s->n_ropes; r++) {
        const rope_state *rs = &st->rope[r];
        if (!(isfinite(rs->tension_n) && isfinite(rs->length_m) && isfinite(rs->length0_m))) {
            snprintf(buf, n, "rope '%s'", s->ropes[r].id);
            return buf;
        }
    }
    for (int c = 0; c < s->n_cranes; c++)
        for (int a = 0; a < s->cranes[c].n_axes; a++)
            if (!isfinite(st->crane[c].q[a])) {
                snprintf(buf, n, "axis '%s' of crane '%s'", s->cranes[c].axes[a].id,
                         s->cranes[c].id);
                return buf;
            }
    return NULL;
}

static void summary_init(summary *sm, const world *w)
{
    const scenario *s = world_scenario(w);
    const world_state *st = world_get_state(w);
    memset(sm, 0, sizeof *sm);
    for (int b = 0; b < s->n_bodies; b++) {
        sm->load_start[b] = sm->load_prev[b] = st->body[b].x;
        sm->load_max_z[b] = st->body[b].x.z;
    }
    for (int c = 0; c < s->n_cranes; c++)
        sm->cap_peak[c] = st->crane[c].capacity_pct;
}

static void summary_update(summary *sm, const world *w)
{
    const scenario *s = world_scenario(w);
    const world_state *st = world_get_state(w);
    for (int b = 0; b < s->n_bodies; b++) {
        vec3 x = st->body[b].x;
        sm->load_path_m[b] += sim_v3len(sim_v3sub(x, sm->load_prev[b]));
        sm->load_prev[b] = x;
        if (x.z > sm->load_max_z[b])
            sm->load_max_z[b] = x.z;
    }
    for (int r = 0; r < s->n_ropes; r++) {
        /* A slack rope has no direction worth reporting: it lies in a curve. */
        if (s->ropes[r].kind != ROPE_HOIST || st->rope[r].slack)
            continue;
        vec3 d = sim_v3sub(rope_end_position(w, &s->ropes[r].top),
                           rope_end_position(w, &s->ropes[r].bottom));
        double l = sim_v3len(d);
        if (!(l > 1e-6))
            continue;
        double deg = atan2(sqrt(d.x * d.x + d.y * d.y), fabs(d.z)) * (180.0 / M_PI);
        if (deg > sm->sway_peak_deg[r]) {
            sm->sway_peak_deg[r] = deg;
            sm->sway_peak_t[r] = st->t;
        }
    }
    for (int c = 0; c < s->n_cranes; c++)
        if (st->crane[c].capacity_pct > sm->cap_peak[c]) {
            sm->cap_peak[c] = st->crane[c].capacity_pct;
            sm->cap_peak_t[c] = st->t;
        }
}

static void summary_list(summary *sm, const char *text)
{
    sm->n_total++;
    if (sm->n_listed < SUMMARY_EVENTS)
        snprintf(sm->listed[sm->n_listed++], sizeof sm->listed[0], "%s", text);
}

static void summary_print(FILE *f, const summary *sm, const world *w, double simulated_s,
                          double wall_s, const char *stop_reason)
{
    const scenario *s = world_scenario(w);
    const world_state *st = world_get_state(w);

    fprintf(f, "scenario   %s\n", s->name[0] ? s->name : "(unnamed)");
    fprintf(f, "simulated  %.3f s in %" PRIu64 " steps of %.6g s (%s)\n", simulated_s, st->tick,
            s->dt, stop_reason);
    fprintf(f, "wall time  %.3f s, %.1f x real time\n", wall_s,
            wall_s > 0 ? simulated_s / wall_s : 0.0);

    for (int b = 0; b < s->n_bodies; b++) {
        if (s->bodies[b].kind != BODY_LOAD)
            continue;
        vec3 a = sm->load_start[b], e = st->body[b].x;
        fprintf(f, "load %s\n", s->bodies[b].id);
        fprintf(f, "  start    (%.3f, %.3f, %.3f) m\n", a.x, a.y, a.z);
        fprintf(f, "  end      (%.3f, %.3f, %.3f) m\n", e.x, e.y, e.z);
        fprintf(f, "  moved    %.3f m (horizontal %.3f m, path %.3f m)\n",
                sim_v3len(sim_v3sub(e, a)),
                sqrt((e.x - a.x) * (e.x - a.x) + (e.y - a.y) * (e.y - a.y)), sm->load_path_m[b]);
        fprintf(f, "  highest  z = %.3f m, %.3f m above its start\n", sm->load_max_z[b],
                sm->load_max_z[b] - a.z);
    }
    for (int r = 0; r < s->n_ropes; r++)
        if (s->ropes[r].kind == ROPE_HOIST)
            fprintf(f, "rope %-12s peak sway %.2f deg from vertical (t = %.2f s)\n", s->ropes[r].id,
                    sm->sway_peak_deg[r], sm->sway_peak_t[r]);
    for (int c = 0; c < s->n_cranes; c++)
        fprintf(f, "crane %-11s peak capacity %.1f %% (t = %.2f s), final radius %.2f m\n",
                s->cranes[c].id, sm->cap_peak[c], sm->cap_peak_t[c], st->crane[c].radius_m);

    fprintf(f, "events    ");
    int any = 0;
    for (int k = 0; k < EV__COUNT; k++)
        if (sm->event_count[k]) {
            fprintf(f, " %s %d", sim_event_name((event_type)k), sm->event_count[k]);
            any = 1;
        }
    if (sm->signal_count) {
        fprintf(f, " signal %d", sm->signal_count);
        any = 1;
    }
    fprintf(f, "%s\n", any ? "" : " none");
    for (int i = 0; i < sm->n_listed; i++)
        fprintf(f, "  %s\n", sm->listed[i]);
    if (sm->n_total > sm->n_listed)
        fprintf(f, "  ... and %d more (use --events for all)\n", sm->n_total - sm->n_listed);
}

/* Everything a run holds from one phase to the next; run_close() frees it whichever phase
 * stopped the run. */
typedef struct {
    options o;
    scenario *scn;
    world *w;
    script sc, cond;
    char *script_text;
    char *resolved; /* the resolved scenario JSON a recording stores, or NULL */
    FILE *csv, *events;
    FILE *report; /* where --summary and --hash go: stdout unless a data stream is there */
    summary *sm;
    rec_writer *rec;
    uint32_t rec_seq;
    uint64_t n_steps;
    world_inputs in;
    uint64_t last_row_tick; /* the tick of the last CSV row written */
    const char *stop_reason;
    double wall_s;
    char err[1024];
} run;

/* Loads the scenario (the resolved one a recording will re-create when --record is given),
 * its conditions and the script. Returns an exit status. */
static int run_load(run *r)
{
    const options *o = &r->o;
    int rc = scenario_load_file(r->scn, o->scenario_path, o->sets, o->n_sets,
                                o->record_path ? &r->resolved : NULL, r->err, sizeof r->err);
    /* A recorded run simulates the world its recording will re-create: the one of the
     * resolved JSON it stores. */
    if (rc == 0 && r->resolved)
        rc = scenario_load_string(r->scn, r->resolved, strlen(r->resolved), o->scenario_path, NULL,
                                  NULL, 0, NULL, r->err, sizeof r->err);
    if (rc) {
        fprintf(stderr, "crane-sim: %s\n", r->err[0] ? r->err : sim_strerror(rc));
        return rc == SIM_ENOMEM ? EXIT_RUNTIME : EXIT_BAD_INPUT;
    }
    if (o->dt > 0)
        r->scn->dt = o->dt;
    if (!(r->scn->dt > 0)) {
        fprintf(stderr, "crane-sim: %s: the scenario's dt %g is not positive\n", o->scenario_path,
                r->scn->dt);
        return EXIT_BAD_INPUT;
    }

    /* The scenario's own timeline of conditions (checked by the loader), played on the
     * world before the script at every step. */
    if (r->scn->conditions[0] &&
        (rc = script_parse(&r->cond, r->scn->conditions, strlen(r->scn->conditions), "conditions",
                           r->scn, r->err, sizeof r->err)) != 0) {
        fprintf(stderr, "crane-sim: %s: %s\n", o->scenario_path, r->err);
        return rc == SIM_ENOMEM ? EXIT_RUNTIME : EXIT_BAD_INPUT;
    }

    if (o->script_path) {
        size_t len = 0;
        r->script_text = sim_read_file(o->script_path, SIM_FILE_MAX, &len);
        if (!r->script_text) {
            fprintf(stderr, "crane-sim: cannot read script '%s': %s\n", o->script_path,
                    strerror(errno));
            return EXIT_BAD_INPUT;
        }
        rc = script_parse(&r->sc, r->script_text, len, o->script_path, r->scn, r->err,
                          sizeof r->err);
        if (rc) {
            fprintf(stderr, "crane-sim: %s\n", r->err[0] ? r->err : sim_strerror(rc));
            return rc == SIM_ENOMEM ? EXIT_RUNTIME : EXIT_BAD_INPUT;
        }
    }
    return EXIT_OK;
}

/* Sets the run's step count from --duration or the script's end, refusing one past the
 * limits. Returns an exit status. */
static int run_count_steps(run *r)
{
    options *o = &r->o;
    const script *sc = &r->sc;
    const double dt = r->scn->dt;

    /* A script that says when it ends sets the duration unless the user did. */
    const char *duration_from = o->duration_given ? "--duration" : "the default duration";
    if (!o->duration_given && sc->n > 0 && sc->cmd[sc->n - 1].kind == SCMD_END) {
        o->duration = sc->cmd[sc->n - 1].t + dt;
        duration_from = "the script's end";
    }

    /* Whole steps; the small slack keeps 60 s / (1/240 s) from becoming 14401 steps. The
     * count is checked as a double, before it becomes an integer (1e300 s would not fit). */
    const double steps = ceil(o->duration / dt - 1e-9);
    if (!(o->duration <= DURATION_MAX_S)) { /* --duration was checked; the script's end not */
        fprintf(stderr, "crane-sim: %s at %.10g s is past the limit of %.10g s (30 days)\n",
                duration_from, o->duration, DURATION_MAX_S);
        return EXIT_BAD_INPUT;
    }
    if (!(steps <= STEPS_MAX)) {
        fprintf(stderr,
                "crane-sim: %s %.10g s at dt %.6g s is %.3g steps; at most %.0e (shorten the "
                "duration or raise --dt)\n",
                duration_from, o->duration, dt, steps, STEPS_MAX);
        return EXIT_BAD_INPUT;
    }
    r->n_steps = (uint64_t)steps;
    return EXIT_OK;
}

/* Creates the world, opens the CSV, events and recording outputs and writes the CSV's
 * header and first row. Returns an exit status. */
static int run_open(run *r)
{
    const options *o = &r->o;
    r->w = world_create(r->scn);
    if (!r->w) {
        fprintf(stderr, "crane-sim: cannot create the world (out of memory)\n");
        return EXIT_RUNTIME;
    }
    if (o->csv_path && !(r->csv = open_output(o->csv_path, "CSV")))
        return EXIT_BAD_INPUT;
    if (o->events_path && !(r->events = open_output(o->events_path, "events")))
        return EXIT_BAD_INPUT;
    /* Reports go where the data streams do not. */
    r->report = (r->csv == stdout || r->events == stdout) ? stderr : stdout;

    const double dt = world_scenario(r->w)->dt;
    memset(&r->in, 0, sizeof r->in);
    summary_init(r->sm, r->w);
    if (o->record_path) {
        rec_header h;
        memset(&h, 0, sizeof h);
        h.protocol_version = PROTO_VERSION;
        snprintf(h.build_id, sizeof h.build_id, "%s", CRANE_BUILD_ID);
        h.dt = dt;
        /* Up to 86400 s / 1e-5 s, which is past a uint32; any count above the run's
         * (at most STEPS_MAX, below UINT32_MAX) means the same: no keyframe after the first. */
        double kf = ceil(o->keyframe_s / dt);
        h.keyframe_steps = o->keyframe_s > 0 ? (uint32_t)(kf < UINT32_MAX ? kf : UINT32_MAX) : 0;
        h.scenario_json = r->resolved;
        h.scenario_len = strlen(r->resolved);
        if (rec_writer_open(&r->rec, o->record_path, &h, r->w, &r->in, r->err, sizeof r->err) !=
            0) {
            fprintf(stderr, "crane-sim: --record: %s\n", r->err);
            return EXIT_BAD_INPUT;
        }
    }
    if (r->csv && (out_csv_header(r->csv, world_scenario(r->w)) || out_csv_row(r->csv, r->w)))
        return EXIT_RUNTIME; /* run_close() names the stream that failed */
    return EXIT_OK;
}

/* A script's pause, resume or reset line as the event the live server sends for its
 * instructor command (docs/crane-sim.md: a "script", b ""), to the events stream and the
 * recording. Returns 0, or -1 when the stream reports an error. */
static int session_event(FILE *events, rec_writer *rec, uint32_t *rec_seq, const char *type,
                         uint8_t pev, uint64_t tick, double dt)
{
    if (rec) {
        rec_event re = {.tick = tick, .seq = ++*rec_seq, .type = pev};
        snprintf(re.a, sizeof re.a, "%s", OUT_SCRIPT_WHO);
        rec_writer_event(rec, &re);
    }
    if (!events)
        return 0;
    return out_event_line(events, &(sim_event_line){.type = type,
                                                    .tick = tick,
                                                    .t = (double)tick * dt,
                                                    .a = OUT_SCRIPT_WHO,
                                                    .b = "",
                                                    .value = 0});
}

/* A script's reset, as the live server's ICMD_RESET: the world starts over but the tick
 * goes on (a tick never names two states), and a drifting LMI sensor, a fault of the
 * crane and not of the lift, stays. Recorded as the server records it: the reset, then
 * the drifts. */
static void session_reset(world *w, rec_writer *rec)
{
    const world_state *st = world_get_state(w);
    const scenario *s = world_scenario(w);
    uint64_t tick = st->tick;
    double drift[SIM_MAX_CRANES];
    for (int c = 0; c < s->n_cranes; c++)
        drift[c] = st->crane[c].lmi_drift_pct;
    if (rec)
        rec_writer_op(rec, tick, &(rec_op){.kind = REC_OP_RESET});
    world_reset(w);
    world_state *fresh = malloc(sizeof *fresh);
    if (fresh) { /* a world_state is large; a reset is rare */
        *fresh = *world_get_state(w);
        fresh->tick = tick;
        world_set_state(w, fresh);
        free(fresh);
    }
    for (int c = 0; c < s->n_cranes; c++)
        if (drift[c] != 0) {
            world_set_lmi_drift(w, c, drift[c]);
            if (rec)
                rec_writer_op(
                    rec, tick,
                    &(rec_op){.kind = REC_OP_LMI_DRIFT, .crane = c, .drift_pct = drift[c]});
        }
}

/* Plays the conditions and the script step by step until the duration or the script's end,
 * writing the signals, events, CSV rows and recording as it goes. Returns an exit status;
 * EXIT_OK leaves why it stopped in r->stop_reason. */
static int run_play(run *r)
{
    world *w = r->w;
    script *sc = &r->sc;
    summary *sm = r->sm;
    FILE *csv = r->csv, *events = r->events;
    rec_writer *rec = r->rec;
    world_inputs *in = &r->in;
    const scenario *s = world_scenario(w);
    const double dt = s->dt;
    const uint64_t flush_steps = (uint64_t)ceil(1.0 / dt); /* a chunk a second, as a server */
    const double rate = r->o.rate;
    script_cmd sigs[SIGNALS_PER_STEP];
    char text[200], where[160];
    int64_t last_row = csv ? 0 : -1;
    int status = EXIT_OK;

    r->stop_reason = "duration reached";
    /* The script's times are the session's clock, as a live session's instructor and crew
     * go by theirs: the world's time, plus what the world stood still while paused, plus
     * the world time each reset took back. Without pause and reset lines it is the world's
     * time itself, to the bit. The run's length (--duration, the steps) is on that clock. */
    double clock_off = 0;
    uint64_t paused_steps = 0;
    int paused = 0, ctl_next = 0;
    double wall0 = now_s();
    for (;;) {
        const world_state *st = world_get_state(w);
        /* Played at the middle of the step: a command takes effect from the step boundary
         * nearest its time (the world's t is a running sum, so "12" may arrive as
         * 11.999999999), and a ramp is sampled where it best represents the whole step.
         * Pause, resume and reset go first, before the other lines of their time. */
        for (; ctl_next < sc->n && sc->cmd[ctl_next].t <= st->t + clock_off + 0.5 * dt;
             ctl_next++) {
            int kind = sc->cmd[ctl_next].kind, err_out = 0;
            if (kind == SCMD_PAUSE && !paused) {
                paused = 1;
                err_out =
                    session_event(events, rec, &r->rec_seq, "paused", PEV_PAUSED, st->tick, dt);
            } else if (kind == SCMD_RESUME && paused) {
                paused = 0;
                err_out =
                    session_event(events, rec, &r->rec_seq, "resumed", PEV_RESUMED, st->tick, dt);
            } else if (kind == SCMD_RESET) {
                double t_before = st->t;
                session_reset(w, rec);
                st = world_get_state(w);
                clock_off += t_before - st->t;
                err_out = session_event(events, rec, &r->rec_seq, "reset", PEV_RESET, st->tick, dt);
                if (csv && !err_out) { /* the rows are on the world's time: row 0 again */
                    err_out = out_csv_row(csv, w);
                    last_row = 0;
                    r->last_row_tick = st->tick;
                }
            } else {
                continue;
            }
            snprintf(text, sizeof text, "t=%9.3f  %-16s line %d", st->t + clock_off,
                     kind == SCMD_PAUSE    ? "paused"
                     : kind == SCMD_RESUME ? "resumed"
                                           : "reset",
                     sc->cmd[ctl_next].line);
            summary_list(sm, text);
            if (err_out)
                goto write_error;
        }
        world_state env_before;
        if (rec)
            env_before = *st;
        /* The scenario's timeline is on the world's time: it stands still while paused and
         * starts over with a reset, as a live session's does. */
        if (!paused)
            script_play(&r->cond, st->t + 0.5 * dt, NULL, w, NULL, 0);
        double gust_before = st->wind.gust_start_s;
        int nsig = script_play(sc, st->t + clock_off + 0.5 * dt, in, w, sigs, SIGNALS_PER_STEP);
        if (clock_off != 0 && st->wind.gust_start_s != gust_before) {
            /* a script's gust starts at its line's time, on the session's clock; the world's
             * wind profile is on the world's, where the live server starts it */
            wind_def wd = st->wind;
            wd.gust_start_s -= clock_off;
            world_set_wind(w, &wd);
        }
        if (rec)
            record_script_ops(rec, &env_before, st, s->n_cranes);
        for (int i = 0; i < nsig; i++) {
            char words[REC_TEXT_LEN];
            out_signal_words(words, sizeof words, &sigs[i], s);
            if (rec) {
                rec_event re = {.tick = st->tick,
                                .seq = ++r->rec_seq,
                                .type = PEV_SIGNAL,
                                .value = sigs[i].axis};
                snprintf(re.a, sizeof re.a, "%s", OUT_SCRIPT_WHO);
                snprintf(re.b, sizeof re.b, "%s", words);
                rec_writer_event(rec, &re);
            }
            sm->signal_count++;
            snprintf(text, sizeof text, "t=%9.3f  signal           %s", st->t, words);
            summary_list(sm, text);
            if (events && out_signal_json(events, &sigs[i], s, st->tick, dt))
                goto write_error;
        }
        if (sc->ended) {
            r->stop_reason = "script end";
            break;
        }
        if (st->tick + paused_steps >= r->n_steps)
            break;
        if (paused) { /* the world stands still; the session's clock goes on */
            paused_steps++;
            clock_off += dt;
            continue;
        }

        uint32_t faults_before = st->faults;
        if (rec)
            rec_writer_inputs(rec, st->tick, in);
        world_step(w, in, dt);
        st = world_get_state(w);

        int nev = 0;
        const sim_event *ev = world_events(w, &nev);
        if (rec) {
            for (int i = 0; i < nev; i++) {
                rec_event re = {.tick = ev[i].tick,
                                .seq = ++r->rec_seq,
                                .type = (uint8_t)ev[i].type,
                                .point = ev[i].point,
                                .value = ev[i].value};
                snprintf(re.a, sizeof re.a, "%s", ev[i].a);
                snprintf(re.b, sizeof re.b, "%s", ev[i].b);
                rec_writer_event(rec, &re);
            }
            rec_writer_after_step(rec, w);
            if (st->tick % flush_steps == 0 && rec_writer_flush(rec) != 0) {
                rec_writer_error(rec, r->err, sizeof r->err);
                fprintf(stderr, "crane-sim: --record: %s\n", r->err);
                status = EXIT_RUNTIME;
                break;
            }
        }
        for (int i = 0; i < nev; i++) {
            double et = (double)ev[i].tick * dt;
            if ((unsigned)ev[i].type < EV__COUNT)
                sm->event_count[ev[i].type]++;
            out_event_text(text, sizeof text, &ev[i], et);
            summary_list(sm, text);
            if (events && out_event_json(events, &ev[i], dt))
                goto write_error;
        }

        /* The world undoes a step that went non-finite and counts it in faults, so a
         * trajectory never holds a NaN; a fault still means the results are not physics. */
        if (st->faults != faults_before) {
            fprintf(stderr,
                    "crane-sim: the step to t = %.6f s (tick %" PRIu64
                    ") produced a non-finite state; the world undid it and stopped the "
                    "bodies; stopping (try a smaller --dt)\n",
                    st->t, st->tick);
            status = EXIT_RUNTIME;
            break;
        }
        const char *bad = non_finite_part(w, where, sizeof where);
        if (bad) {
            fprintf(stderr,
                    "crane-sim: %s is no longer finite at t = %.6f s (tick %" PRIu64
                    "); stopping\n",
                    bad, st->t, st->tick);
            status = EXIT_RUNTIME;
            break;
        }
        summary_update(sm, w);

        if (csv) {
            /* Row k is the first step at or after k / rate of the world's time (a pause
             * writes none, a reset starts over at 0); rate 0 means every step. */
            int64_t row = rate > 0 ? (int64_t)floor(st->t * rate + 1e-9) : (int64_t)st->tick;
            if (row > last_row) {
                if (out_csv_row(csv, w))
                    goto write_error;
                last_row = row;
                r->last_row_tick = st->tick;
            }
        }
    }
    r->wall_s = now_s() - wall0;
    return status;

write_error:
    /* run_close() names the stream that failed. */
    return EXIT_RUNTIME;
}

/* After a run that went well: the final CSV row, --summary and --hash. Returns an exit
 * status. */
static int run_report(run *r)
{
    const world *w = r->w;
    /* The final state always gets a row, so the last line is where the run ended. */
    if (r->csv && r->last_row_tick != world_get_state(w)->tick && out_csv_row(r->csv, w))
        return EXIT_RUNTIME; /* run_close() names the stream that failed */
    if (r->o.summary)
        summary_print(r->report, r->sm, w, world_get_state(w)->t, r->wall_s, r->stop_reason);
    if (r->o.hash)
        fprintf(r->report, "%016" PRIx64 "\n", world_hash(w));
    return EXIT_OK;
}

/* Closes the outputs and frees what the run holds. Returns status, or EXIT_RUNTIME when
 * status was EXIT_OK and closing an output failed. */
static int run_close(run *r, int status)
{
    const options *o = &r->o;
    if (r->rec && rec_writer_close(r->rec, world_get_state(r->w)->tick) != 0 && status == EXIT_OK) {
        fprintf(stderr, "crane-sim: --record: writing %s failed\n", o->record_path);
        status = EXIT_RUNTIME;
    }
    free(r->resolved);
    if (close_output(r->csv, o->csv_path, "CSV") && status == EXIT_OK)
        status = EXIT_RUNTIME;
    if (close_output(r->events, o->events_path, "events") && status == EXIT_OK)
        status = EXIT_RUNTIME;
    world_destroy(r->w);
    script_free(&r->sc);
    script_free(&r->cond);
    free(r->script_text);
    free(r->scn);
    free(r->sm);
    free(r->o.sets);
    return status;
}

int main(int argc, char **argv)
{
    run r;
    memset(&r, 0, sizeof r);
    int rc = parse_args(argc, argv, &r.o);
    if (rc) {
        free(r.o.sets);
        return rc > 0 ? EXIT_OK : EXIT_BAD_INPUT;
    }
    if (r.o.replay_path) {
        free(r.o.sets);
        return sim_replay_main(&(sim_replay_options){.path = r.o.replay_path,
                                                     .csv_path = r.o.csv_path,
                                                     .events_path = r.o.events_path,
                                                     .rate = r.o.rate,
                                                     .hash = r.o.hash});
    }

    int status = EXIT_OK;
    r.scn = calloc(1, sizeof *r.scn);
    r.sm = calloc(1, sizeof *r.sm);
    if (!r.scn || !r.sm) {
        fprintf(stderr, "crane-sim: out of memory\n");
        status = EXIT_RUNTIME;
    }
    if (status == EXIT_OK)
        status = run_load(&r);
    if (status == EXIT_OK)
        status = run_count_steps(&r);
    if (status == EXIT_OK)
        status = run_open(&r);
    if (status == EXIT_OK)
        status = run_play(&r);
    if (status == EXIT_OK)
        status = run_report(&r);
    return run_close(&r, status);
}
