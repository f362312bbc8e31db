/*
 * sv_debrief.c: the debrief of a recorded session, one self-contained HTML file (inline SVG
 * and CSS, no scripts, nothing fetched) that a trainee opens in any browser and prints:
 * the score and every deduction with its replay time, plots of sway, capacity and hook
 * height over time with the events marked, the hook's path over the site in plan view, the
 * hand signals with the operator's responses, and who held which seat. docs/debrief.md
 * describes it.
 *
 * It is made from the recording alone: the player re-simulates it step by step, the
 * examiner (assess/) is fed as the live session fed it (each step's world, then the signals
 * recorded at that tick), so the debrief's deductions are the live ones, and a recording
 * made before assessments existed gets a debrief too. The server writes it when a
 * recording closes, in a detached process (sv_debrief_spawn) so its loop never waits for
 * the re-simulation; crane-server --debrief RECORDING writes it again.
 */
#define _XOPEN_SOURCE 700 /* fork, setsid, nice */
#include "server_local.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#define MAX_SAMPLES 3000 /* per series: enough for a smooth line, small enough to print */
#define MAX_PEOPLE 64

typedef struct {
    double t;
    float sway_deg[SIM_MAX_CRANES], cap_pct[SIM_MAX_CRANES];
    float hook[SIM_MAX_CRANES][3];
} sample;

typedef struct {
    char name[REC_TEXT_LEN];
    char role[REC_TEXT_LEN];
    double joined, left; /* s; left < 0: to the end */
} person;

typedef struct {
    double t;
    uint8_t type;
    char a[REC_TEXT_LEN], b[REC_TEXT_LEN];
} mark;

typedef struct {
    const rec_header *h;
    const rec_info *info;
    const scenario *sc;
    world *w;
    assess *exam;
    double dt, t0, t1;
    sample *s;
    int n_s, cap_s;
    person people[MAX_PEOPLE];
    int n_people;
    mark *marks;
    int n_marks;
    /* who gave each signal fed to the examiner, in its order */
    char who[AS_MAX_SIGNALS][REC_TEXT_LEN];
    int n_who;
    int live_deductions; /* PEV_DEDUCTION events recorded live */
    int live_score_seen;
    double live_score;
    int divergences;
} db_ctx;

void sv_debrief_path(char *out, size_t cap, const char *recording)
{
    size_t n = strlen(recording);
    if (n >= 5 && strcmp(recording + n - 5, ".crec") == 0)
        snprintf(out, cap, "%.*s.html", (int)(n - 5), recording);
    else
        snprintf(out, cap, "%s.html", recording);
}

/* ------------------------------------------------------------------------------------------
 * Collecting: re-simulation, the examiner, the samples.
 */

static void take_sample(db_ctx *c)
{
    if (c->n_s >= c->cap_s)
        return;
    sample *x = &c->s[c->n_s++];
    const world_state *st = world_get_state(c->w);
    x->t = (double)st->tick * c->dt;
    for (int k = 0; k < c->sc->n_cranes; k++) {
        x->sway_deg[k] = (float)(assess_sway_angle(c->w, k) / SIM_DEG);
        x->cap_pct[k] = (float)st->crane[k].capacity_pct;
        vec3 hk = world_hook_position(c->w, k);
        x->hook[k][0] = (float)hk.x;
        x->hook[k][1] = (float)hk.y;
        x->hook[k][2] = (float)hk.z;
    }
}

static void on_event(db_ctx *c, const rec_event *e)
{
    double t = (double)e->tick * c->dt;
    switch (e->type) {
    case PEV_SIGNAL: {
        int sig = sv_assess_signal_number(e->b);
        if (sig < 0)
            break;
        int before = 0, after = 0;
        assess_signals(c->exam, &before);
        assess_signal(c->exam, e->tick, sig);
        assess_signals(c->exam, &after);
        if (after > before && c->n_who < AS_MAX_SIGNALS)
            snprintf(c->who[c->n_who++], REC_TEXT_LEN, "%s", e->a);
        break;
    }
    case PEV_ROLE_JOINED:
        if (c->n_people < MAX_PEOPLE) {
            person *p = &c->people[c->n_people++];
            snprintf(p->name, sizeof p->name, "%s", e->a);
            snprintf(p->role, sizeof p->role, "%s", e->b);
            p->joined = t;
            p->left = -1;
        }
        break;
    case PEV_ROLE_LEFT:
    case PEV_OPERATOR_LOST:
        for (int i = c->n_people - 1; i >= 0; i--)
            if (e->type == PEV_ROLE_LEFT && c->people[i].left < 0 &&
                strcmp(c->people[i].name, e->a) == 0 && strcmp(c->people[i].role, e->b) == 0) {
                c->people[i].left = t;
                break;
            }
        break;
    case PEV_DEDUCTION:
        c->live_deductions++;
        break;
    case PEV_SCORE:
        c->live_score_seen = 1;
        c->live_score = e->value;
        break;
    default:
        break;
    }
    switch (e->type) {
    case PEV_SIM_BASE + EV_COLLISION:
    case PEV_SIM_BASE + EV_OVERLOAD_WARNING:
    case PEV_SIM_BASE + EV_OVERLOAD_CUTOUT:
    case PEV_SIM_BASE + EV_COMPLETE:
    case PEV_FAULT:
    case PEV_WIND_SET:
    case PEV_RESET:
        c->marks[c->n_marks].t = t;
        c->marks[c->n_marks].type = e->type;
        snprintf(c->marks[c->n_marks].a, REC_TEXT_LEN, "%s", e->a);
        snprintf(c->marks[c->n_marks].b, REC_TEXT_LEN, "%s", e->b);
        c->n_marks++;
        break;
    default:
        break;
    }
}

static int collect(db_ctx *c, rec_reader *r, rec_player *p, char *err, size_t errlen)
{
    as_rules rules;
    int rc = assess_rules_parse(&rules, c->sc, c->h->scenario_json, c->h->scenario_len,
                                "the recording's scenario", err, errlen);
    if (rc != 0)
        return rc;
    if (!(c->exam = assess_create(c->sc, &rules))) {
        snprintf(err, errlen, "out of memory");
        return REC_ENOMEM;
    }
    int n_ev = 0;
    const rec_event *ev = rec_reader_events(r, &n_ev);
    c->marks = calloc((size_t)n_ev + 1, sizeof *c->marks);
    uint64_t first = c->info->first_step, last = c->info->last_step;
    uint64_t span = last > first ? last - first : 1;
    uint64_t every = span / MAX_SAMPLES + 1;
    c->cap_s = (int)(span / every) + 2;
    c->s = calloc((size_t)c->cap_s, sizeof *c->s);
    if (!c->marks || !c->s) {
        snprintf(err, errlen, "out of memory");
        return REC_ENOMEM;
    }
    c->t0 = (double)first * c->dt;
    c->t1 = (double)last * c->dt;
    int k = 0;
    uint64_t step = rec_player_step_now(p);
    take_sample(c);
    for (;;) {
        while (k < n_ev && ev[k].tick <= step)
            on_event(c, &ev[k++]);
        rec_step_result res;
        if (rec_player_advance(p, &res) != 0)
            break;
        c->divergences += res.diverged;
        assess_step(c->exam, c->w);
        step = rec_player_step_now(p);
        if ((step - first) % every == 0 || step == last)
            take_sample(c);
    }
    while (k < n_ev)
        on_event(c, &ev[k++]);
    assess_finish(c->exam, c->w);
    return 0;
}

/* ------------------------------------------------------------------------------------------
 * Writing.
 */

/* Text with HTML's five special characters escaped and control characters dropped. */
static void esc(FILE *f, const char *s)
{
    for (const unsigned char *p = (const unsigned char *)s; *p; p++) {
        switch (*p) {
        case '&':
            fputs("&amp;", f);
            break;
        case '<':
            fputs("&lt;", f);
            break;
        case '>':
            fputs("&gt;", f);
            break;
        case '"':
            fputs("&quot;", f);
            break;
        case '\'':
            fputs("&#39;", f);
            break;
        default:
            if (*p >= 0x20 && *p != 0x7f)
                fputc(*p, f);
        }
    }
}

/* "mm:ss.s", or "h:mm:ss.s" from an hour: the replay time the windowed client shows. */
static void clock_text(char *buf, size_t cap, double t)
{
    if (!(t >= 0))
        t = 0;
    long long ds = (long long)floor(t * 10 + 0.5);
    long long s = ds / 10;
    if (s >= 3600)
        snprintf(buf, cap, "%lld:%02lld:%02lld.%lld", s / 3600, s / 60 % 60, s % 60, ds % 10);
    else
        snprintf(buf, cap, "%02lld:%02lld.%lld", s / 60, s % 60, ds % 10);
}

static const char *const crane_colour[SIM_MAX_CRANES] = {"#1f5fbf", "#7b3fb0", "#0f8a6a",
                                                         "#a8620e"};

#define PW 900.0 /* plot width and height in SVG units */
#define PH 170.0
#define PL 56.0 /* left margin for the axis labels */

static double px_of(const db_ctx *c, double t)
{
    double span = c->t1 > c->t0 ? c->t1 - c->t0 : 1;
    return PL + (t - c->t0) / span * (PW - PL - 10);
}

/* The time axis, the event lines and the deduction numbers over a plot of height PH. */
static void plot_marks(FILE *f, const db_ctx *c)
{
    int n = 0;
    const as_signal *sg = assess_signals(c->exam, &n);
    for (int i = 0; i < n; i++) {
        double x = px_of(c, (double)sg[i].tick * c->dt);
        fprintf(f, "<line class=\"sig\" x1=\"%.1f\" y1=\"8\" x2=\"%.1f\" y2=\"%.0f\"/>", x, x,
                PH - 20);
    }
    for (int i = 0; i < c->n_marks; i++) {
        if (c->marks[i].type != PEV_SIM_BASE + EV_COLLISION)
            continue;
        double x = px_of(c, c->marks[i].t);
        fprintf(f, "<line class=\"col\" x1=\"%.1f\" y1=\"8\" x2=\"%.1f\" y2=\"%.0f\"/>", x, x,
                PH - 20);
    }
    const as_deduction *d = assess_deductions(c->exam, &n);
    for (int i = 0; i < n; i++) {
        double x = px_of(c, (double)d[i].tick * c->dt);
        fprintf(f,
                "<line class=\"ded\" x1=\"%.1f\" y1=\"8\" x2=\"%.1f\" y2=\"%.0f\"/>"
                "<text class=\"dednum\" x=\"%.1f\" y=\"8\">%d</text>",
                x, x, PH - 20, x + 2, i + 1);
    }
    /* time axis: ticks every nice interval */
    double span = c->t1 - c->t0;
    double step = span > 1200 ? 300 : span > 300 ? 60 : span > 120 ? 20 : span > 30 ? 10 : 2;
    fprintf(f, "<line class=\"axis\" x1=\"%.0f\" y1=\"%.0f\" x2=\"%.0f\" y2=\"%.0f\"/>", PL,
            PH - 20, PW - 10, PH - 20);
    for (double t = ceil(c->t0 / step) * step; t <= c->t1 + 1e-9; t += step) {
        char lab[32];
        clock_text(lab, sizeof lab, t);
        fprintf(f, "<text class=\"tick\" x=\"%.1f\" y=\"%.0f\">%s</text>", px_of(c, t), PH - 5,
                lab);
    }
}

typedef enum { SERIES_SWAY, SERIES_CAP, SERIES_HEIGHT } series;

static double series_value(const sample *x, int crane, series which)
{
    switch (which) {
    case SERIES_SWAY:
        return x->sway_deg[crane];
    case SERIES_CAP:
        return x->cap_pct[crane];
    case SERIES_HEIGHT:
        return x->hook[crane][2];
    }
    return 0;
}

static void plot(FILE *f, const db_ctx *c, series which, const char *id, const char *title,
                 const char *unit, double lo, double hi)
{
    for (int i = 0; i < c->n_s; i++)
        for (int k = 0; k < c->sc->n_cranes; k++) {
            double v = series_value(&c->s[i], k, which);
            if (isfinite(v)) {
                lo = v < lo ? v : lo;
                hi = v > hi ? v : hi;
            }
        }
    if (!(hi > lo))
        hi = lo + 1;
    double top = 12, bot = PH - 24;
    fprintf(f,
            "<figure class=\"plot\" id=\"%s\"><figcaption>%s (%s)</figcaption>"
            "<svg viewBox=\"0 0 %.0f %.0f\" width=\"100%%\" role=\"img\" aria-label=\"%s\">",
            id, title, unit, PW, PH, title);
    /* value axis: bottom, top and the LMI thresholds on the capacity plot */
    double marks_v[4] = {lo, hi, 90, 100};
    int n_v = which == SERIES_CAP ? 4 : 2;
    for (int m = 0; m < n_v; m++) {
        double v = marks_v[m];
        if (v < lo || v > hi)
            continue;
        double y = bot - (v - lo) / (hi - lo) * (bot - top);
        fprintf(f,
                "<line class=\"%s\" x1=\"%.0f\" y1=\"%.1f\" x2=\"%.0f\" y2=\"%.1f\"/>"
                "<text class=\"vtick\" x=\"%.0f\" y=\"%.1f\">%.3g</text>",
                m >= 2 ? (v >= 100 ? "limit" : "warn") : "grid", PL, y, PW - 10, y, PL - 4, y + 4,
                v);
    }
    for (int k = 0; k < c->sc->n_cranes; k++) {
        fprintf(f, "<polyline class=\"line\" stroke=\"%s\" points=\"", crane_colour[k]);
        for (int i = 0; i < c->n_s; i++) {
            double v = series_value(&c->s[i], k, which);
            if (!isfinite(v))
                continue;
            fprintf(f, "%.1f,%.1f ", px_of(c, c->s[i].t), bot - (v - lo) / (hi - lo) * (bot - top));
        }
        fputs("\"/>", f);
    }
    plot_marks(f, c);
    fputs("</svg></figure>\n", f);
}

/* Plan view: the obstacles, targets and cranes as they stand, the hook's path over them,
 * the deductions where they happened (those with a place). North (+y) is up. */
/* The plan's extent (b: x0, y0, x1, y1): the hooks' paths, the cranes, the targets and the
 * obstacles, with a margin; 20 m around the origin when there is nothing finite. */
static void plan_bounds(const db_ctx *c, double b[4])
{
    const scenario *sc = c->sc;
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
#define GROW(px, py)                                                                               \
    do {                                                                                           \
        double gx_ = (px), gy_ = (py);                                                             \
        if (isfinite(gx_) && isfinite(gy_)) {                                                      \
            x0 = gx_ < x0 ? gx_ : x0;                                                              \
            x1 = gx_ > x1 ? gx_ : x1;                                                              \
            y0 = gy_ < y0 ? gy_ : y0;                                                              \
            y1 = gy_ > y1 ? gy_ : y1;                                                              \
        }                                                                                          \
    } while (0)
    for (int i = 0; i < c->n_s; i++)
        for (int k = 0; k < sc->n_cranes; k++)
            GROW(c->s[i].hook[k][0], c->s[i].hook[k][1]);
    for (int k = 0; k < sc->n_cranes; k++)
        GROW(sc->cranes[k].position.x, sc->cranes[k].position.y);
    for (int i = 0; i < sc->n_targets; i++)
        GROW(sc->targets[i].position.x, sc->targets[i].position.y);
    for (int i = 0; i < sc->n_obstacles; i++) {
        const obstacle_def *o = &sc->obstacles[i];
        double r = hypot(o->half.x, o->half.y);
        GROW(o->center.x - r, o->center.y - r);
        GROW(o->center.x + r, o->center.y + r);
    }
#undef GROW
    if (!(x1 >= x0))
        x0 = y0 = -10, x1 = y1 = 10;
    double m = 0.06 * fmax(x1 - x0, y1 - y0) + 1;
    b[0] = x0 - m, b[1] = y0 - m, b[2] = x1 + m, b[3] = y1 + m;
}

static void plan(FILE *f, const db_ctx *c)
{
    const scenario *sc = c->sc;
    double b[4];
    plan_bounds(c, b);
    double x0 = b[0], y0 = b[1], x1 = b[2], y1 = b[3];
    fprintf(f,
            "<figure class=\"plan\" id=\"plan\"><figcaption>Plan view: the hook's path over "
            "the site (north up, m)</figcaption><svg viewBox=\"%.2f %.2f %.2f %.2f\" "
            "width=\"100%%\" role=\"img\" aria-label=\"plan view\">",
            x0, -y1, x1 - x0, y1 - y0);
    double sw = (x1 - x0) / 400; /* a stroke width that reads at any site size */
    for (int i = 0; i < sc->n_obstacles; i++) {
        const obstacle_def *o = &sc->obstacles[i];
        fprintf(f,
                "<rect class=\"%s\" x=\"%.3f\" y=\"%.3f\" width=\"%.3f\" height=\"%.3f\" "
                "stroke-width=\"%.3f\" transform=\"rotate(%.3f %.3f %.3f)\"><title>",
                o->kind == OBST_SUPPORT ? "support" : "structure", o->center.x - o->half.x,
                -o->center.y - o->half.y, 2 * o->half.x, 2 * o->half.y, sw, -o->yaw / SIM_DEG,
                o->center.x, -o->center.y);
        esc(f, o->id);
        fputs("</title></rect>", f);
    }
    for (int i = 0; i < sc->n_targets; i++) {
        const target_def *t = &sc->targets[i];
        fprintf(f,
                "<circle class=\"target\" cx=\"%.3f\" cy=\"%.3f\" r=\"%.3f\" stroke-width=\"%.3f\">"
                "<title>",
                t->position.x, -t->position.y, fmax(t->pos_tol_m, 3 * sw), 2 * sw);
        esc(f, t->id);
        fputs("</title></circle>", f);
    }
    for (int k = 0; k < sc->n_cranes; k++) {
        fprintf(f, "<circle class=\"crane\" cx=\"%.3f\" cy=\"%.3f\" r=\"%.3f\"><title>",
                sc->cranes[k].position.x, -sc->cranes[k].position.y, 6 * sw);
        esc(f, sc->cranes[k].id);
        fputs("</title></circle>", f);
        fprintf(f, "<polyline class=\"path\" stroke=\"%s\" stroke-width=\"%.3f\" points=\"",
                crane_colour[k], 2.5 * sw);
        for (int i = 0; i < c->n_s; i++)
            fprintf(f, "%.2f,%.2f ", c->s[i].hook[k][0], -c->s[i].hook[k][1]);
        fputs("\"/>", f);
    }
    int n = 0;
    const as_deduction *d = assess_deductions(c->exam, &n);
    for (int i = 0; i < n; i++) {
        vec3 p = d[i].point;
        if (p.x == 0 && p.y == 0 && p.z == 0)
            continue;
        fprintf(f,
                "<circle class=\"dedpt\" cx=\"%.3f\" cy=\"%.3f\" r=\"%.3f\"/>"
                "<text class=\"dedlab\" x=\"%.3f\" y=\"%.3f\" font-size=\"%.3f\">%d</text>",
                p.x, -p.y, 5 * sw, p.x + 6 * sw, -p.y - 6 * sw, 14 * sw, i + 1);
    }
    fputs("</svg></figure>\n", f);
}

static const char *role_word(int role)
{
    return proto_role_name((proto_role)role);
}

static void signals_section(FILE *f, const db_ctx *c)
{
    int n = 0;
    const as_signal *sg = assess_signals(c->exam, &n);
    fputs("<h2>Signals and the operator's responses</h2>\n", f);
    if (n == 0) {
        fputs("<p>No hand signals were given.</p>\n", f);
        return;
    }
    const as_rules *r = assess_rules(c->exam);
    /* a timeline: each timed signal's bar runs to its response */
    double h = 60;
    fprintf(f,
            "<figure class=\"plot\" id=\"signals\"><svg viewBox=\"0 0 %.0f %.0f\" width=\"100%%\" "
            "role=\"img\" aria-label=\"signal timeline\">",
            PW, h);
    fprintf(f, "<line class=\"axis\" x1=\"%.0f\" y1=\"40\" x2=\"%.0f\" y2=\"40\"/>", PL, PW - 10);
    for (int i = 0; i < n; i++) {
        double ts = (double)sg[i].tick * c->dt;
        double x = px_of(c, ts);
        if (sg[i].timed) {
            double te = sg[i].end_tick ? (double)sg[i].end_tick * c->dt : c->t1;
            fprintf(f, "<rect class=\"%s\" x=\"%.1f\" y=\"30\" width=\"%.1f\" height=\"8\"/>",
                    sg[i].late ? "late" : "ontime", x, fmax(1.5, px_of(c, te) - x));
        }
        fprintf(f, "<circle class=\"sigpt\" cx=\"%.1f\" cy=\"40\" r=\"3\"/>", x);
        fprintf(f, "<text class=\"siglab\" x=\"%.1f\" y=\"%d\">%s</text>", x, i % 2 ? 24 : 14,
                sim_signal_name(sg[i].signal));
    }
    fputs("</svg></figure>\n", f);
    fputs("<table class=\"signals\"><thead><tr><th>replay time</th><th>step</th><th>signal</th>"
          "<th>from</th><th>response</th><th>result</th></tr></thead><tbody>\n",
          f);
    for (int i = 0; i < n; i++) {
        char tt[32];
        clock_text(tt, sizeof tt, (double)sg[i].tick * c->dt);
        fprintf(f, "<tr class=\"%s\"><td>%s</td><td>%" PRIu64 "</td><td>%s</td><td>",
                sg[i].late ? "late" : "", tt, sg[i].tick, sim_signal_name(sg[i].signal));
        esc(f, i < c->n_who ? c->who[i] : "");
        fputs("</td>", f);
        if (!sg[i].timed)
            fputs("<td>–</td><td>not timed</td>", f);
        else if (sg[i].answered)
            fprintf(f, "<td>%.2f s</td><td>%s</td>",
                    (double)(sg[i].response_tick - sg[i].tick) * c->dt,
                    sg[i].late ? "late" : "in time");
        else
            fprintf(f, "<td>none</td><td>%s</td>", sg[i].late ? "not obeyed" : "superseded");
        fputs("</tr>\n", f);
    }
    fprintf(f,
            "</tbody></table>\n<p class=\"note\">A STOP is answered when every axis is below "
            "%.0f %% of its top speed (limit %.1f s, EMERGENCY STOP %.1f s); a motion signal when "
            "its axis moves the signalled way faster than %.0f %% of its top speed (limit %.1f s)."
            "</p>\n",
            r->rest_fraction * 100, r->stop_limit_s, r->estop_limit_s, r->motion_fraction * 100,
            r->motion_limit_s);
}

static void seats_section(FILE *f, const db_ctx *c)
{
    fputs("<h2>Who held which seat</h2>\n<table class=\"seats\"><thead><tr><th>seat</th>"
          "<th>name</th><th>joined</th><th>left</th></tr></thead><tbody>\n",
          f);
    for (int i = 0; i < c->n_people; i++) {
        char a[32], b[32];
        clock_text(a, sizeof a, c->people[i].joined);
        if (c->people[i].left >= 0)
            clock_text(b, sizeof b, c->people[i].left);
        else
            snprintf(b, sizeof b, "the end");
        fputs("<tr><td>", f);
        esc(f, c->people[i].role);
        fputs("</td><td>", f);
        esc(f, c->people[i].name);
        fprintf(f, "</td><td>%s</td><td>%s</td></tr>\n", a, b);
    }
    if (c->n_people == 0)
        fputs("<tr><td colspan=\"4\">nobody joined</td></tr>\n", f);
    fputs("</tbody></table>\n<p class=\"note\">Seats of the session: ", f);
    if (c->h->n_seats == 0)
        fputs("none recorded", f);
    for (int i = 0; i < c->h->n_seats; i++) {
        const rec_seat *s = &c->h->seats[i];
        fprintf(f, "%s%s", i ? ", " : "", role_word(s->role));
        if (s->crane >= 0 && s->crane < c->sc->n_cranes) {
            fputc(' ', f);
            esc(f, c->sc->cranes[s->crane].id);
        }
        fprintf(f, " (%u)", (unsigned)s->capacity);
    }
    fputs(".</p>\n", f);
}

static const char CSS[] =
    "body{font:14px/1.4 'DejaVu Sans',Arial,sans-serif;color:#111;margin:24px auto;"
    "max-width:960px;padding:0 12px}"
    "h1{font-size:22px;margin:0 0 4px}h2{font-size:17px;margin:22px 0 6px;"
    "border-bottom:1px solid #bbb}"
    ".score{font-size:30px;font-weight:bold}.pass{color:#17752c}.fail{color:#b01515}"
    "table{border-collapse:collapse;width:100%}td,th{border:1px solid #ccc;padding:3px 6px;"
    "text-align:left;vertical-align:top}th{background:#eee}tr.late td{background:#fde8e8}"
    "figure{margin:8px 0}figcaption{font-weight:bold;margin-bottom:2px}"
    "svg{background:#fafafa;border:1px solid #ddd}"
    ".line{fill:none;stroke-width:1.6}.grid{stroke:#ccc;stroke-width:.5}"
    ".warn{stroke:#e0a000;stroke-dasharray:4 3}.limit{stroke:#c00;stroke-dasharray:4 3}"
    ".axis{stroke:#555}.tick,.vtick{font-size:10px;fill:#444}.tick{text-anchor:middle}"
    ".vtick{text-anchor:end}.sig{stroke:#3a78d8;stroke-width:.8;stroke-dasharray:2 2}"
    ".col{stroke:#f08c00;stroke-width:1.2}.ded{stroke:#d01010;stroke-width:1.4}"
    ".dednum{font-size:10px;fill:#d01010;font-weight:bold}"
    ".structure{fill:#9aa3ad;stroke:#4a525a}.support{fill:#e6cf9c;stroke:#8b6d2c}"
    ".target{fill:none;stroke:#17752c}.crane{fill:#222}.path{fill:none}"
    ".dedpt{fill:#d01010}.dedlab{fill:#d01010;font-weight:bold}"
    ".late{fill:#d01010}.ontime{fill:#2a9d4a}.sigpt{fill:#3a78d8}"
    ".plan svg{max-height:520px}.siglab{font-size:9px;fill:#234}.note{color:#555;font-size:12px}"
    ".warning{background:#fff3cd;border:1px solid #e0c060;padding:6px}"
    "@page{size:A4;margin:14mm}"
    "@media print{body{margin:0;max-width:none;font-size:11px}svg{border:none}"
    "figure,table,tr{page-break-inside:avoid}h2{page-break-after:avoid}}";

/* The title, what was recorded when, and the warnings a reader must see before the score. */
static void header_section(FILE *f, const db_ctx *c, const char *recording)
{
    const scenario *sc = c->sc;
    int n = 0;
    assess_deductions(c->exam, &n);
    double score = assess_score(c->exam);
    /* A recording not closed is a session whose server died (crash, kill -9): its report
     * covers the intact part, and says so where a reader cannot miss it. */
    const char *incomplete = c->info->closed ? "" : " (incomplete)";
    fputs("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>Debrief: ", f);
    esc(f, sc->name);
    fprintf(f, "%s</title>\n<style>%s</style></head><body>\n<h1>Debrief: ", incomplete, CSS);
    esc(f, sc->name);
    fputs(incomplete, f);
    fputs("</h1>\n<p class=\"note\">Recording ", f);
    esc(f, recording);
    char a[32], b[32];
    clock_text(a, sizeof a, c->t0);
    clock_text(b, sizeof b, c->t1);
    fprintf(f, ", session %" PRIu32 ", %s to %s (steps %" PRIu64 " to %" PRIu64 ", %.4g s each)",
            c->h->session_id, a, b, c->info->first_step, c->info->last_step, c->dt);
    if (c->h->start_unix_ms) {
        time_t secs = (time_t)(c->h->start_unix_ms / 1000);
        struct tm tm;
        char when[40];
        if (gmtime_r(&secs, &tm) && strftime(when, sizeof when, "%Y-%m-%d %H:%M UTC", &tm))
            fprintf(f, ", started %s", when);
    }
    fputs(".</p>\n", f);
    if (!c->info->closed)
        fprintf(f,
                "<p class=\"warning\" id=\"incomplete\">INCOMPLETE: the server stopped before "
                "this session ended (it crashed or was killed), and its recording was never "
                "closed. This report covers the intact part, to %s (step %" PRIu64 "); the "
                "score counts what happened until then.</p>\n",
                b, c->info->last_step);
    if (c->divergences > 0 || c->info->damaged)
        fprintf(f,
                "<p class=\"warning\">The re-simulation of this recording %s: the plots may "
                "differ from what the crew saw.</p>\n",
                c->info->damaged ? "ends at a damaged chunk" : "diverged from its stored hashes");
    if (c->live_score_seen && (c->live_deductions != n || fabs(c->live_score - score) > 0.05))
        fprintf(f,
                "<p class=\"warning\">The live session scored %.1f with %d deductions; this "
                "re-run of its recording scores %.1f with %d.</p>\n",
                c->live_score, c->live_deductions, score, n);
}

/* The score, the completion and the table of deductions. */
static void score_section(FILE *f, const db_ctx *c)
{
    const as_rules *r = assess_rules(c->exam);
    int n = 0;
    const as_deduction *d = assess_deductions(c->exam, &n);
    double score = assess_score(c->exam);
    int pass = assess_passed(c->exam);
    char a[32];
    fprintf(f,
            "<section id=\"score\"><h2>Score</h2><p><span class=\"score %s\" id=\"score-value\">"
            "%.1f / %.0f</span> <span class=\"score %s\">%s</span> (pass mark %.0f; %d "
            "deduction%s)</p>\n",
            pass ? "pass" : "fail", score, r->max_points, pass ? "pass" : "fail",
            pass ? "PASS" : "FAIL", r->pass_points, n, n == 1 ? "" : "s");
    uint64_t done = assess_completed_tick(c->exam);
    if (done) {
        clock_text(a, sizeof a, (double)done * c->dt);
        fprintf(f, "<p>The lift was completed at %s (step %" PRIu64 ").</p>\n", a, done);
    } else if (c->sc->n_targets > 0) {
        fputs("<p>The lift was not completed.</p>\n", f);
    }
    fputs("<table class=\"deductions\" id=\"deductions\"><thead><tr><th>#</th><th>replay time"
          "</th><th>step</th><th>rule</th><th>what</th><th>points</th></tr></thead><tbody>\n",
          f);
    for (int i = 0; i < n; i++) {
        clock_text(a, sizeof a, (double)d[i].tick * c->dt);
        fprintf(f,
                "<tr class=\"deduction\"><td>%d</td><td>%s</td><td>%" PRIu64 "</td><td>%s</td><td>",
                i + 1, a, d[i].tick, assess_kind_name(d[i].kind));
        esc(f, d[i].text);
        fprintf(f, "</td><td>−%.4g</td></tr>\n", d[i].points);
    }
    if (n == 0)
        fputs("<tr><td colspan=\"6\">no deductions</td></tr>\n", f);
    fputs("</tbody></table>\n<p class=\"note\">The replay time and step are those of the "
          "windowed client's replay timeline: an instructor jumps there from its deduction list "
          "(D).</p></section>\n",
          f);
}

/* The time series, one line per crane. */
static void plots_section(FILE *f, const db_ctx *c)
{
    const scenario *sc = c->sc;
    fputs("<h2>Over time</h2>\n<p class=\"note\">Red lines: deductions (numbered as above); "
          "orange: collisions; dashed blue: hand signals. One line per crane:",
          f);
    for (int k = 0; k < sc->n_cranes; k++) {
        fprintf(f, " <span style=\"color:%s\">&#9632; ", crane_colour[k]);
        esc(f, sc->cranes[k].id);
        fputs("</span>", f);
    }
    fputs(".</p>\n", f);
    plot(f, c, SERIES_SWAY, "plot-sway", "Sway angle of the hoist rope", "deg", 0, 2);
    plot(f, c, SERIES_CAP, "plot-capacity", "Capacity (LMI)", "%", 0, 100);
    plot(f, c, SERIES_HEIGHT, "plot-height", "Hook height", "m", INFINITY, -INFINITY);
}

static int write_html(FILE *f, const db_ctx *c, const char *recording)
{
    header_section(f, c, recording);
    score_section(f, c);
    plots_section(f, c);
    plan(f, c);
    signals_section(f, c);
    seats_section(f, c);
    if (assess_dropped(c->exam))
        fprintf(f, "<p class=\"warning\">%d deductions or signals did not fit the lists.</p>\n",
                assess_dropped(c->exam));
    fputs("</body></html>\n", f);
    return ferror(f) ? -1 : 0;
}

/* The examiner's score and deductions into res. */
static void fill_result(const db_ctx *c, sv_debrief_result *res)
{
    int n = 0;
    const as_deduction *d = assess_deductions(c->exam, &n);
    res->score = assess_score(c->exam);
    res->passed = assess_passed(c->exam);
    res->d = n > 0 ? calloc((size_t)n, sizeof *res->d) : NULL;
    res->n = res->d ? n : 0;
    for (int i = 0; i < res->n; i++) {
        res->d[i].tick = d[i].tick;
        res->d[i].t = (double)d[i].tick * c->dt;
        snprintf(res->d[i].kind, sizeof res->d[i].kind, "%s", assess_kind_name(d[i].kind));
        res->d[i].points = d[i].points;
        snprintf(res->d[i].text, sizeof res->d[i].text, "%s", d[i].text);
    }
}

int sv_debrief_write(const char *recording, const char *out_path, sv_debrief_result *res, char *err,
                     size_t errlen)
{
    rec_reader *r = NULL;
    rec_player *p = NULL;
    db_ctx c;
    memset(&c, 0, sizeof c);
    int rc = rec_reader_open(&r, recording, sv_record_build_id(), err, errlen);
    if (rc == 0)
        rc = rec_player_create(&p, r, err, errlen);
    if (rc == 0) {
        c.h = rec_reader_header(r);
        c.info = rec_reader_info(r);
        c.w = rec_player_world(p);
        c.sc = world_scenario(c.w);
        c.dt = c.sc->dt;
        char why[400];
        rc = collect(&c, r, p, why, sizeof why);
        if (rc != 0)
            snprintf(err, errlen, "%s: %s", recording, why);
    }
    if (rc == 0) {
        char tmp[1100];
        snprintf(tmp, sizeof tmp, "%s.tmp%ld", out_path, (long)getpid());
        FILE *f = fopen(tmp, "w");
        if (!f) {
            snprintf(err, errlen, "%s: %s", tmp, strerror(errno));
            rc = SV_EIO;
        } else {
            int wr = write_html(f, &c, recording);
            if (fclose(f) != 0 || wr != 0) {
                snprintf(err, errlen, "%s: write failed", tmp);
                rc = SV_EIO;
            } else if (rename(tmp, out_path) != 0) {
                snprintf(err, errlen, "%s: %s", out_path, strerror(errno));
                rc = SV_EIO;
            }
            if (rc != 0)
                remove(tmp);
        }
    }
    if (rc == 0 && res)
        fill_result(&c, res);
    assess_destroy(c.exam);
    free(c.s);
    free(c.marks);
    rec_player_destroy(p);
    rec_reader_close(r);
    return rc;
}

void sv_debrief_spawn(char (*files)[512], int n)
{
    if (n <= 0)
        return;
    fflush(NULL); /* nothing buffered is written twice by the child */
    pid_t pid = fork();
    if (pid < 0) {
        fprintf(stderr, "debrief: %s: cannot fork: %s\n", files[0], strerror(errno));
        return;
    }
    if (pid == 0) {
        /* The child forks the writer and leaves at once, so the server reaps it now and
         * the writer, whose parent is then gone, is never a zombie of the server's. */
        if (fork() != 0)
            _exit(0);
        setsid();
        /* below the servers and benchmarks that share the machine */
        errno = 0;
        if (nice(10) == -1 && errno != 0)
            fprintf(stderr, "debrief: nice: %s\n", strerror(errno));
        for (int i = 0; i < n; i++) {
            char out[1024], err[1024];
            sv_debrief_path(out, sizeof out, files[i]);
            if (sv_debrief_write(files[i], out, NULL, err, sizeof err) == 0)
                fprintf(stderr, "debrief written to %s\n", out);
            else
                fprintf(stderr, "debrief: %s\n", err);
        }
        _exit(0);
    }
    while (waitpid(pid, NULL, 0) < 0 && errno == EINTR)
        ;
}

/* 1 when a and b name the same file (both exist and are one inode, or the same text). */
static int same_file(const char *a, const char *b)
{
    struct stat sa, sb;
    if (stat(a, &sa) == 0 && stat(b, &sb) == 0)
        return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
    return strcmp(a, b) == 0;
}

/* The recording's row in DATA_DIR's catalog, when there is a catalog (none is created) and
 * the row is there, takes the score and the deductions: a recording made before there
 * were assessments gets them too. */
static void store_in_catalog(const sv_config *cfg, const char *recording,
                             const sv_debrief_result *res, FILE *out)
{
    const char *dir = cfg->data_dir ? cfg->data_dir : "crane-data";
    char file[1200], err[1024];
    struct stat sb;
    snprintf(file, sizeof file, "%s/%s", dir, SV_CATALOG_FILE);
    sv_catalog *c = NULL;
    if (stat(file, &sb) != 0 || sv_catalog_open(&c, dir, err, sizeof err) != 0)
        return;
    sv_rec_entry *rows = NULL;
    int n = 0;
    if (sv_catalog_list(c, &rows, &n) == 0)
        for (int i = 0; i < n; i++) {
            if (rows[i].result == SV_REC_RUNNING || !same_file(rows[i].file, recording))
                continue;
            rows[i].score = res->score;
            rows[i].passed = res->passed;
            rows[i].deductions = res->n;
            if (sv_catalog_update(c, &rows[i]) == 0 &&
                sv_catalog_set_deductions(c, rows[i].id, res->d, res->n) == 0)
                fprintf(out, "catalog %" PRId64 " score %.1f\n", rows[i].id, res->score);
            break;
        }
    free(rows);
    sv_catalog_close(c);
}

int sv_debrief_main(const sv_config *cfg, FILE *out)
{
    char path[1024], err[1024];
    sv_debrief_path(path, sizeof path, cfg->debrief);
    sv_debrief_result res;
    memset(&res, 0, sizeof res);
    if (sv_debrief_write(cfg->debrief, path, &res, err, sizeof err) != 0) {
        fprintf(stderr, "crane-server: --debrief: %s\n", err);
        return SV_EXIT_RUNTIME;
    }
    fprintf(out, "debrief %s\n", path);
    store_in_catalog(cfg, cfg->debrief, &res, out);
    free(res.d);
    return SV_EXIT_OK;
}
