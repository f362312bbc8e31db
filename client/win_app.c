/*
 * win_app.c: crane-client's windowed mode (windowed_run). It opens the window, joins the
 * session through the client core, builds the scene from the scenario in the welcome, and
 * then every frame: polls input (levers for an operator, hand signals for a signal person,
 * session commands for an instructor, cameras for everyone), services the network, takes
 * the interpolated view (cl_client_view), updates the box instances, fills the HUD and
 * draws. With --screenshot it writes a PNG (and FILE.json with the render time and camera)
 * after --after seconds of session and exits. Everything the loop touches is allocated
 * before the first frame.
 *
 * In a replay session every role sees the timeline (hud_draw.c) and the instructor's keys
 * drive the replay (play, seek, speed, step, marks, branch, and D: the list of the
 * recording's deductions, numbered as its debrief numbers them, Enter jumps to one). The
 * client checks what the server would refuse (a step while playing, a seek past the end, a
 * branch while playing, wind in a replay) before sending: the server counts a refused
 * command as a bad message, and a peer with too many of those is kicked.
 *
 * Start-up is short because its slow steps overlap: the connection starts as soon as the
 * display answers, and a helper thread keeps servicing it (handshake, welcome, first
 * snapshots) and bakes the font while the main thread creates the window and the GL context
 * and compiles the shaders. The thread is joined before the first frame, so the client core
 * is only ever used by one thread at a time.
 */
#define _POSIX_C_SOURCE 200809L
#include "app.h"
#include "gfx_local.h"
#include "snd.h"

#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#define DEG (3.14159265358979323846 / 180.0)
#define FRAME_SAMPLES 8192

typedef struct {
    const app_options *o;
    win_window *win;
    gfx_renderer *ren;
    hud_font font;
    gfx_scene *scene;
    hud_batch *batch;
    hud_info hud;
    cl_client *cl;
    const scenario *scn;
    gfx_camlist cams;
    input_map map;
    win_input in;
    proto_view view;
    double render_t;
    int have_view, built;
    uint32_t session_id;
    int crane_shown;
    uint32_t switches;
    double last_signal_sent;
    int instructor_session;
    int gusts;
    int turbulence; /* the '.' key's turbulence is on */
    /* The mean wind this instructor works from: the scenario's at the join, then every
     * wind_set. The snapshots carry the gusting anemometer reading, which a key press must
     * not add to (] ] ] from 2 m/s once gave 4, 6, 6.83). */
    double wind_mean, wind_dir;
    /* The admin's lobby: the library's row chosen, and when it was last asked for. */
    int lobby_sel;
    double lobby_asked;
    uint8_t *shot;
    size_t shot_cap; /* bytes */
    int shot_req, shot_count;
    float frame_ms[FRAME_SAMPLES];
    int n_frames;
    double t_start, t_first_frame, t_joined;
    /* start-up steps, CLOCK_MONOTONIC (0: not reached) */
    double t_display, t_window, t_renderer, t_warm, t_font, t_welcome, t_snapshot;
    double cpu_first_frame; /* process CPU seconds (every thread) at the first frame */
    uint32_t first_tick;
    double rate_t0, snap_rate;
    uint64_t rate_n0;
    int exit_status;
    uint32_t roster_gen; /* roster generation shown in the HUD */
    double list_asked;   /* when the instructor last asked for the session list */
    /* replay: the status generation seen and when it arrived (the playhead runs on from
     * it while playing); a first F9 arms the branch for BRANCH_CONFIRM_S */
    uint32_t replay_gen;
    double replay_at;
    uint64_t replay_prev_step; /* the step of the status before */
    double branch_armed;
    /* the recording picker: catalog generation seen, when asked, the selected row's id */
    uint32_t rec_gen, rec_gen_asked;
    double rec_asked;
    uint32_t rec_sel_id;
    /* the deduction list (D in a replay): open, the selected row (the rows and their words
     * are the server's MSG_REPLAY_DEDUCTIONS, cl_client_replay_deductions) */
    int ded_open, ded_sel;
    int mouse_left_prev;
    int ended; /* the server stopped answering: the last state stays on screen */
    int lmi_failed[SIM_MAX_CRANES]; /* an instructor's LMI fault is on (fault events) */
    double still_since;             /* the shown crane at rest since (0: moving) */
    int hook_cam;                   /* F11: the hook camera's inset is on */
    snd_system *snd;                /* never NULL after setup (silent without a device) */
    double end_armed;               /* the instructor's first Ctrl+E (ends on a second) */
    /* the chart each crane's LMI uses: the scenario's, then every `switched` config=... (the
     * operator's own knob at once) */
    int chart_sel[SIM_MAX_CRANES];
    int caught_up;               /* this session's CATCH_UP is shown */
    int horn_on[SIM_MAX_CRANES]; /* the crane's horn sounds (horn events; off when lost) */
    /* the signal persons who joined (name -> vantage point id, from role_joined), and the
     * vantage point of the last signal's giver: the signal inset shows that figure */
    char signaler[8][PROTO_NAME_LEN + 1];
    char signaler_vp[8][SIM_ID_LEN];
    int n_signalers;
    int signal_vantage;
    int panel_drag; /* the instructor is dragging the LMI panel with the left button */
    /* a signal person's Tab: the crane index the next signals go to, -1 every crane */
    int signal_to;
} app;

/* How long the signal inset stays after a signal (s of the client's clock). */
#define SIGNAL_INSET_S 8.0

#define BRANCH_CONFIRM_S 2.0
#define END_CONFIRM_S 3.0
#define DED_ROWS 12 /* deduction rows shown at once */
#define PICKER_REFRESH_S 5.0

static double mono_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* The display name when --name is not given: the login name, else "crane-client". */
static const char *default_name(void)
{
    const char *u = getenv("USER");
    return u && *u && strlen(u) <= PROTO_NAME_LEN ? u : "crane-client";
}

static void add_msg(app *a, float r, float g, float b, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));

static void add_msg(app *a, float r, float g, float b, const char *fmt, ...)
{
    char text[sizeof a->hud.msg[0]];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    const float rgb[3] = {r, g, b};
    hud_msg_add(&a->hud, mono_now(), rgb, text);
}

/* What a crew calls a participant of an event: "the bundle", "the truck bed", "TC1's jib",
 * "the rig's post", "the ground" (ids with their underscores as spaces; a crane by its
 * id). */
static void crew_name(const scenario *s, const char *id, char *out, size_t n)
{
    char w[2 * SIM_ID_LEN + 2];
    snprintf(w, sizeof w, "%s", id);
    for (char *p = w; *p; p++)
        if (*p == '_')
            *p = ' ';
    char *slash = strchr(w, '/');
    if (slash) { /* crane/part */
        *slash = '\0';
        int lower = 1;
        for (const char *p = w; *p; p++)
            lower &= !(*p >= 'A' && *p <= 'Z');
        snprintf(out, n, "%s%s's %s", lower ? "the " : "", w, slash + 1);
        return;
    }
    if (s && scenario_find_crane(s, id) >= 0) {
        snprintf(out, n, "%s", w);
        return;
    }
    snprintf(out, n, "the %s", w);
}

/* The support a target stands on (the obstacle under its position), for "set on the pad";
 * the target's own name when there is none. */
static void target_words(const scenario *s, const char *target_id, char *out, size_t n)
{
    for (int t = 0; s && t < s->n_targets; t++) {
        const target_def *td = &s->targets[t];
        if (strcmp(td->id, target_id) != 0)
            continue;
        for (int o = 0; o < s->n_obstacles; o++) {
            const obstacle_def *ob = &s->obstacles[o];
            if (ob->kind == OBST_SUPPORT && fabs(td->position.x - ob->center.x) <= ob->half.x &&
                fabs(td->position.y - ob->center.y) <= ob->half.y) {
                crew_name(s, ob->id, out, n);
                return;
            }
        }
    }
    crew_name(s, target_id, out, n);
}

/* The HUD's roster from the server's MSG_ROSTER (re-sent on every join and leave). */
static void roster_update(app *a)
{
    uint32_t gen;
    const msg_roster *r = cl_client_roster(a->cl, &gen);
    if (gen == a->roster_gen)
        return;
    a->roster_gen = gen;
    hud_info *h = &a->hud;
    h->n_roster = 0;
    for (int i = 0; i < r->n && h->n_roster < HUD_MAX_ROSTER; i++) {
        const char *crane = r->c[i].crane >= 0 && r->c[i].crane < a->scn->n_cranes
                                ? a->scn->cranes[r->c[i].crane].id
                                : NULL;
        snprintf(h->roster[h->n_roster++], sizeof h->roster[0], "%s  (%s%s%s) %u ms", r->c[i].name,
                 proto_role_name((proto_role)r->c[i].role), crane ? "/" : "", crane ? crane : "",
                 (unsigned)r->c[i].rtt_ms);
    }
}

/* No hand signal on the banner or on the signal persons' figures. */
static void clear_signal(app *a)
{
    a->hud.signal[0] = '\0';
    a->hud.signal_who[0] = '\0';
    a->hud.signal_slowly = 0;
    a->scene->signal = -1;
    a->scene->signal_slowly = 0;
}

/* The faults that change what the LMI panel says, per crane (from the fault events). */
static void note_fault(app *a, const msg_event *e)
{
    int c = scenario_find_crane(a->scn, e->a);
    if (strcmp(e->b, "clear") == 0) {
        for (int i = 0; i < SIM_MAX_CRANES; i++)
            if (c < 0 || i == c)
                a->lmi_failed[i] = 0;
    } else if (strcmp(e->b, "lmi_fail") == 0 && c >= 0) {
        a->lmi_failed[c] = 1;
    }
}

static const char *fault_words(const char *name)
{
    if (strcmp(name, "hoist_brake") == 0)
        return "the hoist brake slips";
    if (strcmp(name, "slew_jam") == 0)
        return "the slew drive jams";
    if (strcmp(name, "lmi_fail") == 0)
        return "the load moment limiter is out of service";
    if (strcmp(name, "clear") == 0)
        return "faults cleared";
    return name;
}

/* A signal person's vantage point by name (the newest join of a name wins; the oldest
 * entry goes when the table is full). */
static void note_signaler(app *a, const char *name, const char *vantage)
{
    int i = 0;
    while (i < a->n_signalers && strcmp(a->signaler[i], name) != 0)
        i++;
    if (i == 8) {
        memmove(a->signaler[0], a->signaler[1], sizeof a->signaler[0] * 7);
        memmove(a->signaler_vp[0], a->signaler_vp[1], sizeof a->signaler_vp[0] * 7);
        i = 7;
    } else if (i == a->n_signalers) {
        a->n_signalers++;
    }
    /* the names are cut as the server cuts them (PROTO_NAME_LEN), the ids at SIM_ID_LEN */
    snprintf(a->signaler[i], sizeof a->signaler[i], "%.*s", (int)sizeof a->signaler[i] - 1, name);
    snprintf(a->signaler_vp[i], sizeof a->signaler_vp[i], "%.*s", (int)sizeof a->signaler_vp[i] - 1,
             vantage);
}

/* The vantage point index of the signal person named name (the first signal vantage point
 * when the name is not known: one who joined before this client did). */
static int signaler_vantage(const app *a, const char *name)
{
    for (int i = 0; i < a->n_signalers; i++)
        if (strcmp(a->signaler[i], name) == 0)
            return gfx_signal_vantage(a->scn, a->signaler_vp[i]);
    return gfx_signal_vantage(a->scn, NULL);
}

/* A `switched` event's configuration knob ("config=alt" / "config=base"): the chart the
 * crane's LMI now uses, for everyone's load chart panel. */
static void note_config(app *a, const msg_event *e)
{
    for (int c = 0; c < a->scn->n_cranes && c < SIM_MAX_CRANES; c++) {
        const crane_def *cd = &a->scn->cranes[c];
        if (strcmp(cd->id, e->a) != 0 || cd->n_charts < 2)
            continue;
        if (strstr(e->b, "config=alt"))
            a->chart_sel[c] = 1;
        else if (strstr(e->b, "config=base"))
            a->chart_sel[c] = 0;
    }
}

/* What the server says a joiner missed (CATCH_UP, once a session), shown at once: the
 * signal in force on the banner (not a STOP the crane answered, which is over) and the
 * targets already done in the messages. */
static void catch_up(app *a)
{
    const msg_catch_up *cu = cl_client_catch_up(a->cl);
    if (a->caught_up || !cu)
        return;
    a->caught_up = 1;
    int sig = (cu->flags & PROTO_CU_SIGNAL) ? cu->signal : -1;
    int stop = sig == SIG_STOP || sig == SIG_EMERGENCY_STOP || sig == SIG_DOG_EVERYTHING;
    if (sig >= 0 && !(stop && (cu->flags & PROTO_CU_ANSWERED))) {
        hud_info *h = &a->hud;
        snprintf(h->signal, sizeof h->signal, "%s", sim_signal_name(sig));
        snprintf(h->signal_who, sizeof h->signal_who, "from %s", cu->signaller);
        h->signal_slowly = (cu->flags & PROTO_CU_SLOWLY) != 0;
        h->signal_t = mono_now();
        a->scene->signal = sig;
        a->scene->signal_slowly = h->signal_slowly;
    }
    char nb[2 * SIM_ID_LEN + 16];
    for (int i = 0; i < cu->n_targets && i < a->scn->n_targets; i++)
        if (cu->done >> i & 1u) {
            target_words(a->scn, a->scn->targets[i].id, nb, sizeof nb);
            add_msg(a, 0.3f, 1, 0.4f, "%s: set before you joined", nb);
        }
    if (cu->flags & PROTO_CU_COMPLETE)
        add_msg(a, 0.3f, 1, 0.4f, "the task is complete");
}

/* A crane's horn on or off (its horn events), for the sound and the HUD's HORN line. */
static void note_horn(app *a, const char *crane, int on)
{
    int c = scenario_find_crane(a->scn, crane);
    if (c >= 0 && c < SIM_MAX_CRANES)
        a->horn_on[c] = on;
}

static void on_event(app *a, const msg_event *e)
{
    char na[2 * SIM_ID_LEN + 16], nb[2 * SIM_ID_LEN + 16];
    crew_name(a->scn, e->a, na, sizeof na);
    crew_name(a->scn, e->b, nb, sizeof nb);
    switch (e->type) {
    case EV_COLLISION:
        add_msg(a, 1, 0.35f, 0.3f, "%s touched %s (%.1f m/s)", na, nb, e->value);
        break;
    case EV_COLLISION_END:
        break; /* the touch was news; its end is not worth a line of three */
    case EV_COMPLETE:
        target_words(a->scn, e->b, nb, sizeof nb);
        add_msg(a, 0.3f, 1, 0.4f, "%s is set on %s (%.0f mm from the mark)", na, nb,
                e->value * 1000.0);
        break;
    case EV_OVERLOAD_WARNING:
        add_msg(a, 1, 0.85f, 0.1f, "%s at %.0f %% of chart: LMI warning", e->a, e->value);
        break;
    case EV_OVERLOAD_CUTOUT:
        add_msg(a, 1, 0.2f, 0.1f, "%s LMI cut-out at %.0f %%: only moves that take load off", e->a,
                e->value);
        break;
    case EV_OVERLOAD_CLEAR:
        break; /* one message per crossing: the panel says NORMAL again */
    case EV_LIMIT_REACHED:
        add_msg(a, 0.85f, 0.85f, 0.7f, "%s: %s at its end stop", e->a, e->b);
        break;
    case PEV_SIGNAL: {
        /* b is "NAME[ MOVE_SLOWLY][ to CRANE]" (the server's relay), value the number */
        hud_info *h = &a->hud;
        char name[sizeof e->b];
        snprintf(name, sizeof name, "%s", e->b);
        const char *to = strstr(e->b, " to ");
        char *sp = strchr(name, ' ');
        h->signal_slowly =
            sp && strncmp(sp + 1, "MOVE_SLOWLY", 11) == 0 && (sp[12] == '\0' || sp[12] == ' ');
        if (sp)
            *sp = '\0';
        int sig = sim_signal_find(name);
        if (sig < 0 && e->value >= 0 && e->value < SIG__COUNT)
            sig = (int)e->value;
        snprintf(h->signal, sizeof h->signal, "%s", name);
        snprintf(h->signal_who, sizeof h->signal_who, "from %s%s", e->a, to ? to : "");
        h->signal_t = mono_now();
        a->scene->signal = sig;
        a->scene->signal_slowly = h->signal_slowly;
        a->signal_vantage = signaler_vantage(a, e->a);
        char words[sizeof e->b];
        snprintf(words, sizeof words, "%s", e->b);
        for (char *p = words; *p; p++)
            if (*p == '_')
                *p = ' ';
        add_msg(a, 0.6f, 0.8f, 1, "signal: %s (%s)", words, e->a);
        snd_radio_click(a->snd);
        break;
    }
    case PEV_ROLE_JOINED:
    case PEV_ROLE_LEFT: {
        /* b is "role" or "role/crane": "operator of TC1", "signal person" */
        char role[sizeof e->b + 24];
        const char *slash = strchr(e->b, '/');
        int rl = slash ? (int)(slash - e->b) : (int)strlen(e->b);
        if (rl == 6 && strncmp(e->b, "signal", 6) == 0)
            snprintf(role, sizeof role, "signal person");
        else
            snprintf(role, sizeof role, "%.*s", rl, e->b);
        if (slash)
            snprintf(role + strlen(role), sizeof role - strlen(role), " of %s", slash + 1);
        if (e->type == PEV_ROLE_JOINED && rl == 6 && strncmp(e->b, "signal", 6) == 0 && slash)
            note_signaler(a, e->a, slash + 1);
        if (e->type == PEV_ROLE_JOINED)
            add_msg(a, 0.8f, 0.9f, 1, "%s joined as %s", e->a, role);
        else
            add_msg(a, 1, 0.7f, 0.4f, "%s (%s) left", e->a, role);
        break;
    }
    case PEV_OPERATOR_LOST:
        add_msg(a, 1, 0.4f, 0.2f, "%s lost its operator: the crane brakes", e->a);
        note_horn(a, e->a, 0); /* a held horn stops with its operator's hands */
        break;
    case PEV_HORN:
        note_horn(a, e->a, strcmp(e->b, "on") == 0);
        break;
    case PEV_DEADMAN:
        add_msg(a, 1, 0.6f, 0.2f, "%s: no input from the operator, levers to neutral", e->a);
        break;
    case PEV_SWITCHED:
        note_config(a, e);
        if (strncmp(e->b, "lmi_bypass=on", 13) == 0)
            add_msg(a, 1, 0.3f, 0.2f, "switched %s %s: LMI BYPASSED", e->a, e->b);
        else
            add_msg(a, 0.5f, 0.9f, 1, "switched %s %s", e->a, e->b);
        break;
    case PEV_PAUSED:
        add_msg(a, 1, 0.9f, 0.3f, "paused by %s", e->a);
        break;
    case PEV_RESUMED:
        add_msg(a, 0.8f, 1, 0.8f, "resumed by %s", e->a);
        break;
    case PEV_RESET:
        add_msg(a, 1, 0.9f, 0.3f, "session reset by %s", e->a);
        clear_signal(a); /* a signal given before the reset is no longer standing */
        break;
    case PEV_WIND_SET:
        a->wind_mean = e->value;
        a->wind_dir = e->point.x;
        add_msg(a, 0.8f, 0.9f, 1, "wind set to %.1f m/s by %s", e->value, e->a);
        break;
    case PEV_GUST:
        add_msg(a, 0.8f, 0.9f, 1, "%s: %.1f m/s by %s", e->b, e->value, e->a);
        break;
    case PEV_FAULT:
        note_fault(a, e);
        /* Only an instructor gets a hidden one (point.x 0): say it is hidden from the crew. */
        add_msg(a, 1, 0.4f, 0.2f, "%s%s%s%s", e->a, e->a[0] ? ": " : "", fault_words(e->b),
                e->point.x != 0 ? " (announced)" : " (hidden from the crew)");
        break;
    case PEV_SESSION_ENDED:
        add_msg(a, 1, 0.4f, 0.2f, "session ended");
        break;
    case PEV_REPLAY_END:
        add_msg(a, 1, 0.9f, 0.3f, "replay reached the end");
        break;
    case PEV_REPLAY_DIVERGED: {
        const msg_replay_status *rs = cl_client_replay_status(a->cl, NULL);
        char at[24];
        hud_format_clock(at, sizeof at, rs ? e->value * rs->dt : 0);
        add_msg(a, 1, 0.2f, 0.15f, "REPLAY DIVERGED at %s (%s): the re-simulation differs", at,
                e->a);
        hud_replay *r = &a->hud.replay;
        if (!r->diverged && e->value >= 0) {
            r->diverged = 1;
            r->diverged_step = (uint64_t)e->value;
        }
        break;
    }
    case PEV_RECORDING_STOPPED:
        add_msg(a, 1, 0.4f, 0.2f, "RECORDING STOPPED: %s", e->b[0] ? e->b : "(no reason given)");
        break;
    case PEV_DEDUCTION:
        add_msg(a, 1, 0.55f, 0.2f, "DEDUCTION -%.3g (%s): %s", e->value, e->a, e->b);
        break;
    case PEV_SCORE:
        add_msg(a, strcmp(e->a, "pass") == 0 ? 0.3f : 1, strcmp(e->a, "pass") == 0 ? 1 : 0.4f, 0.3f,
                "SCORE %.1f (%s), %s", e->value, e->a, e->b);
        break;
    case PEV_BRANCH_OPENED:
        add_msg(a, 0.3f, 1, 0.4f, "BRANCH opened: %s, operator code %s", e->a, e->b);
        if (!a->o->quiet)
            fprintf(stderr, "crane-client: branch opened: %s, operator code %s\n", e->a, e->b);
        break;
    default:
        add_msg(a, 0.8f, 0.8f, 0.8f, "%s %s %s", proto_event_name(e->type), e->a, e->b);
        break;
    }
}

static int default_camera(app *a, const cl_welcome *w)
{
    const scenario *s = a->scn;
    int idx = -1;
    if (a->o->camera) {
        idx = gfx_camlist_find(&a->cams, a->o->camera);
        if (idx < 0)
            fprintf(stderr, "crane-client: no camera '%s'; using the role's default\n",
                    a->o->camera);
    }
    if (idx >= 0)
        return idx;
    if (w->role == ROLE_OPERATOR && w->crane >= 0) {
        for (int i = 0; i < a->cams.n; i++)
            if (a->cams.cam[i].kind == GFX_CAM_CAB && a->cams.cam[i].index == w->crane)
                return i;
    }
    const char *want = w->role == ROLE_SIGNAL       ? "signal"
                       : w->role == ROLE_INSTRUCTOR ? "instructor"
                                                    : NULL;
    if (want)
        for (int i = 0; i < a->cams.n; i++)
            if (a->cams.cam[i].kind == GFX_CAM_VANTAGE &&
                strncmp(s->vantages[a->cams.cam[i].index].role, want, strlen(want)) == 0)
                return i;
    return gfx_camlist_find(&a->cams, w->role == ROLE_OBSERVER ? "follow" : "free");
}

static void build_scene(app *a)
{
    const cl_welcome *w = cl_client_welcome(a->cl);
    a->scn = cl_client_scenario(a->cl);
    gfx_scene_build(a->scene, a->scn);
    gfx_camlist_init(&a->cams, a->scn);
    a->cams.current = default_camera(a, w);
    char err[256];
    input_map_build(&a->map, a->scn, w->role == ROLE_OPERATOR ? w->crane : -1, a->o->gamepad_path,
                    err, sizeof err);
    if (err[0])
        fprintf(stderr, "crane-client: %s\n", err);
    /* The knobs start where the scenario does (docs/protocol.md 4.4). */
    a->switches = w->role == ROLE_OPERATOR ? script_initial_switches(a->scn, w->crane) : 0;
    a->hud.role = w->role;
    a->crane_shown =
        w->role == ROLE_OPERATOR && w->crane >= 0 ? w->crane : (a->scn->n_cranes > 0 ? 0 : -1);
    a->session_id = w->session_id;
    a->instructor_session = (int)w->session_id;
    a->wind_mean = a->scn->wind.speed_mps;
    a->wind_dir = a->scn->wind.direction_rad;
    a->hud.n_roster = 0; /* filled from the server's roster */
    a->roster_gen = 0;
    /* a new session: it says itself whether it is a replay */
    memset(&a->hud.replay, 0, sizeof a->hud.replay);
    a->replay_gen = 0;
    a->replay_prev_step = 0;
    a->branch_armed = 0;
    clear_signal(a); /* the last session's */
    a->caught_up = 0;
    memset(a->horn_on, 0, sizeof a->horn_on);
    a->hud.picker.open = 0;
    a->scene->show_target = a->hud.brief.open && a->scn->n_targets > 0 ? 0 : -1;
    for (int c = 0; c < a->scn->n_cranes && c < SIM_MAX_CRANES; c++)
        a->chart_sel[c] = a->scn->cranes[c].chart;
    a->n_signalers = 0; /* the last session's */
    a->signal_vantage = -1;
    a->signal_to = -1; /* every crane, until Tab chooses one */
    static char help[8192];
    /* from the binding table the keys are dispatched on (input_map.c): it cannot drift */
    input_help_build(help, sizeof help, w->role, &a->map);
    a->hud.help_text = help;
    a->built = 1;
    a->first_tick = w->tick;
    a->t_joined = mono_now();
    if (!a->o->quiet)
        fprintf(stderr, "crane-client: joined session %u as %s; scenario '%s'; camera %s\n",
                w->session_id, proto_role_name(w->role), a->scn->name,
                a->cams.cam[a->cams.current].name);
}

static void send_instr(app *a, msg_instructor *m)
{
    m->session_id = (uint32_t)a->instructor_session;
    int r = cl_client_send_instructor(a->cl, m);
    if (r != 0)
        add_msg(a, 1, 0.5f, 0.3f, "instructor command failed: %s", cl_strerror(r));
}

/* The newest replay status (NULL in a live session) and, in *step, the step it shows now:
 * statuses come twice a second, and while the replay plays the playhead runs on from the
 * last one at its speed. */
static const msg_replay_status *replay_now(app *a, double *step)
{
    uint32_t gen;
    const msg_replay_status *rs = cl_client_replay_status(a->cl, &gen);
    if (!rs)
        return NULL;
    double now = mono_now();
    if (gen != a->replay_gen) {
        a->replay_gen = gen;
        a->replay_at = now;
        /* Back in time (a seek, a previous mark): the last signal heard was given after
         * this moment, so the banner would lie. */
        if (rs->step < a->replay_prev_step)
            clear_signal(a);
        a->replay_prev_step = rs->step;
    }
    double s = (double)rs->step;
    if (rs->playing && rs->dt > 0)
        s += (now - a->replay_at) * rs->speed / rs->dt;
    if (s > (double)rs->last_step)
        s = (double)rs->last_step;
    if (s < (double)rs->first_step)
        s = (double)rs->first_step;
    *step = s;
    return rs;
}

/* A replay command for the session on screen (not the one the session picker selects). */
static void send_replay(app *a, msg_instructor *m)
{
    m->session_id = a->session_id;
    int r = cl_client_send_instructor(a->cl, m);
    if (r != 0)
        add_msg(a, 1, 0.5f, 0.3f, "replay command failed: %s", cl_strerror(r));
}

static void replay_seek(app *a, const msg_replay_status *rs, double step)
{
    if (step < (double)rs->first_step)
        step = (double)rs->first_step;
    if (step > (double)rs->last_step)
        step = (double)rs->last_step;
    msg_instructor m;
    memset(&m, 0, sizeof m);
    m.cmd = ICMD_SEEK;
    m.arg = (uint64_t)llround(step);
    send_replay(a, &m);
}

/* 1 when the timeline has a mark after (dir > 0) or before (dir < 0) step. Only the first
 * PROTO_MAX_MARKS events are marked: past the last one the server may know more. */
static int mark_beyond(app *a, double step, int dir)
{
    const msg_replay_marks *mk = cl_client_replay_marks(a->cl);
    if (dir > 0 && mk->n == PROTO_MAX_MARKS)
        return 1;
    for (int i = 0; i < mk->n; i++)
        if (dir > 0 ? (double)mk->m[i].step > step + 0.5 : (double)mk->m[i].step < step - 0.5)
            return 1;
    return 0;
}

/* The recording's deductions as the server sent them with the marks (MSG_REPLAY_DEDUCTIONS):
 * in step order, which is the order the debrief numbers them in, so row #3 here is deduction
 * 3 of the debrief. NULL until they came (they follow the marks at the join). */
static const msg_replay_deductions *ded_list(app *a)
{
    return cl_client_replay_deductions(a->cl);
}

/* The deduction list's keys while it is open: up and down select, Enter jumps the replay
 * to the selected deduction's step, D or Escape closes it. Returns 1 when it took the key. */
static int ded_key(app *a, int k)
{
    if (!a->ded_open)
        return 0;
    double step;
    const msg_replay_status *rs = replay_now(a, &step);
    const msg_replay_deductions *dl = ded_list(a);
    int n = dl ? dl->n : 0;
    if (!rs) {
        a->ded_open = 0; /* not a replay any more */
        return 0;
    }
    if (k == WK_ESCAPE || k == WK_LETTER('D'))
        a->ded_open = 0;
    else if (k == WK_UP || k == WK_DOWN)
        a->ded_sel += k == WK_DOWN ? 1 : -1;
    else if (k == WK_HOME || k == WK_END)
        a->ded_sel = k == WK_HOME ? 0 : n - 1;
    else if (k == WK_ENTER && n > 0) {
        if (a->ded_sel >= n)
            a->ded_sel = n - 1;
        if (a->ded_sel < 0)
            a->ded_sel = 0;
        /* Stand just before it and step onto it (paused), as ICMD_NEXT_EVENT does: the
         * server then sends its recorded event, so the message log says it too. Playing,
         * the replay runs onto it by itself. */
        uint64_t to = dl->d[a->ded_sel].step;
        if (to > rs->first_step) {
            replay_seek(a, rs, (double)(to - 1));
            if (!rs->playing) {
                msg_instructor m;
                memset(&m, 0, sizeof m);
                m.cmd = ICMD_STEP;
                send_replay(a, &m);
            }
        } else {
            replay_seek(a, rs, (double)to);
        }
        char at[24];
        hud_format_clock(at, sizeof at, (double)to * rs->dt);
        add_msg(a, 0.8f, 0.9f, 1, "deduction %d: %s (step %llu)", a->ded_sel + 1, at,
                (unsigned long long)to);
    } else
        return 0;
    if (a->ded_sel > n - 1)
        a->ded_sel = n - 1;
    if (a->ded_sel < 0)
        a->ded_sel = 0;
    return 1;
}

/* The list, top right, over the scene: number, replay time, step and words (points, rule,
 * what) of each deduction, all of them from the start of the replay. */
static void ded_draw(app *a, int win_w, int win_h)
{
    double step;
    const msg_replay_status *rs = replay_now(a, &step);
    if (!a->ded_open || !rs)
        return;
    const msg_replay_deductions *dl = ded_list(a);
    int n = dl ? dl->n : 0;
    int first = a->ded_sel - DED_ROWS + 1 > 0 ? a->ded_sel - DED_ROWS + 1 : 0;
    int rows = n - first < DED_ROWS ? n - first : DED_ROWS;
    /* wide enough for the words, as the debrief's table has them, and clear of the LMI
     * panel (its right edge at 342 px), whose lettering would show through */
    float w = (float)win_w - 382 < 620 ? (float)win_w - 382 : 620, line = 20,
          x = (float)win_w - w - 16, y = hud_deduction_list_y(win_w, win_h);
    static const float back[3] = {0.06f, 0.07f, 0.09f};
    static const float head[4] = {1, 0.85f, 0.35f, 1}, text[4] = {0.92f, 0.92f, 0.92f, 1};
    static const float sel[4] = {0.35f, 0.75f, 1, 1};
    hud_backdrop(a->batch, x - 8, y - 18, w + 16, line * (float)(rows + 2) + 10, back);
    hud_text(a->batch, 1, x, y, head,
             !dl ? "Deductions: waiting for the server"
             : n ? "Deductions: Enter jumps, D closes"
                 : "No deductions");
    for (int i = 0; i < rows; i++) {
        int d = first + i;
        char at[24], row[96], said[200], words[200];
        hud_format_clock(at, sizeof at, (double)dl->d[d].step * rs->dt);
        snprintf(row, sizeof row, "%s#%-3d %s  step %llu", d == a->ded_sel ? "> " : "  ", d + 1, at,
                 (unsigned long long)dl->d[d].step);
        float ry = y + line * (float)(i + 1);
        float rw = hud_text(a->batch, 1, x, ry, d == a->ded_sel ? sel : text, row) + 12;
        /* the points, the rule and what happened, as the debrief's table has them */
        snprintf(said, sizeof said, "-%.3g %s: %s", (double)dl->d[d].points, dl->d[d].rule,
                 dl->d[d].text);
        hud_fit_text(a->batch->font, 0, words, sizeof words, said, w - rw);
        hud_text(a->batch, 0, x + rw, ry, d == a->ded_sel ? sel : text, words);
    }
    if (n == PROTO_MAX_DEDUCTIONS)
        hud_text(a->batch, 1, x, y + line * (float)(rows + 1), text,
                 "(the first ones only: the debrief has all)");
}

/* An instructor's key in a replay session. Returns 1 when it was a replay key. */
static int replay_key(app *a, int k)
{
    const win_input *in = &a->in;
    double step;
    const msg_replay_status *rs = replay_now(a, &step);
    if (!rs)
        return 0;
    msg_instructor m;
    memset(&m, 0, sizeof m);
    char at[24];
    hud_format_clock(at, sizeof at, step * rs->dt);
    int free_cam = a->cams.cam[a->cams.current].kind == GFX_CAM_FREE;
    int act = input_action_for_key(k, in->shift, in->ctrl, ROLE_INSTRUCTOR, 1, NULL);
    if (act == IA_R_PLAY) {
        if (rs->playing) {
            m.cmd = ICMD_PAUSE;
        } else {
            if (step >= (double)rs->last_step) /* at the end: play it again from the start */
                replay_seek(a, rs, (double)rs->first_step);
            m.cmd = ICMD_RESUME;
        }
        send_replay(a, &m);
    } else if (act == IA_R_SEEK && !free_cam) {
        double s = (in->shift ? 60.0 : 10.0) / rs->dt;
        replay_seek(a, rs, step + (k == WK_RIGHT ? s : -s));
    } else if (act == IA_R_ENDS) {
        replay_seek(a, rs, k == WK_HOME ? (double)rs->first_step : (double)rs->last_step);
    } else if (act == IA_R_SPEED) {
        float sp = k == WK_EQUAL ? rs->speed * 2 : rs->speed * 0.5f;
        sp = sp < PROTO_SPEED_MIN ? PROTO_SPEED_MIN : sp > PROTO_SPEED_MAX ? PROTO_SPEED_MAX : sp;
        if (sp == rs->speed) {
            add_msg(a, 0.8f, 0.8f, 0.8f, "replay speed is at its %s (%gx)",
                    k == WK_EQUAL ? "maximum" : "minimum", (double)sp);
        } else {
            m.cmd = ICMD_SPEED;
            m.speed = sp;
            send_replay(a, &m);
        }
    } else if (act == IA_R_STEP) {
        if (rs->playing)
            add_msg(a, 0.8f, 0.8f, 0.8f, "pause the replay (P) to step it");
        else if (rs->step >= rs->last_step)
            add_msg(a, 0.8f, 0.8f, 0.8f, "the replay is at its end");
        else {
            m.cmd = ICMD_STEP;
            send_replay(a, &m);
        }
    } else if (act == IA_R_MARK) {
        int dir = k == WK_LETTER('N') ? 1 : -1;
        if (!mark_beyond(a, step, dir)) {
            add_msg(a, 0.8f, 0.8f, 0.8f, "no timeline mark %s %s", dir > 0 ? "after" : "before",
                    at);
        } else {
            m.cmd = dir > 0 ? ICMD_NEXT_EVENT : ICMD_PREV_EVENT;
            m.event_type = PROTO_ANY_EVENT;
            send_replay(a, &m);
        }
    } else if (act == IA_R_DEDUCTIONS) {
        a->ded_open = 1;
        a->ded_sel = 0;
    } else if (act == IA_R_BRANCH) {
        double now = mono_now();
        if (rs->playing) {
            add_msg(a, 1, 0.9f, 0.3f, "pause the replay (P) where the branch should start");
        } else if (a->branch_armed > 0 && now - a->branch_armed <= BRANCH_CONFIRM_S) {
            a->branch_armed = 0;
            m.cmd = ICMD_BRANCH;
            send_replay(a, &m);
            add_msg(a, 0.8f, 0.9f, 1, "asked for a live session from %s (step %llu)", at,
                    (unsigned long long)rs->step);
        } else {
            a->branch_armed = now;
            add_msg(a, 1, 0.9f, 0.3f,
                    "F9 again within 2 s: branch a new live session from %s (step %llu)", at,
                    (unsigned long long)rs->step);
        }
    } else if (k == WK_LBRACKET || k == WK_RBRACKET || k == WK_SEMICOLON || k == WK_APOSTROPHE ||
               k == WK_COMMA || (k >= WK_F(5) && k <= WK_F(8)) ||
               (k == WK_LETTER('R') && in->ctrl)) {
        /* the server refuses these in a replay (and counts each as a bad message) */
        add_msg(a, 0.8f, 0.8f, 0.8f,
                "wind, faults and reset belong to live sessions: the recording decides them");
    } else {
        return 0;
    }
    return 1;
}

/* Keeps the picker's selection on a real entry: 0..n-1, 0 for an empty list. */
static void picker_clamp(hud_picker *p, int n)
{
    if (p->sel > n - 1)
        p->sel = n - 1;
    if (p->sel < 0)
        p->sel = 0;
}

/* Opens the recording picker and asks for the catalog. */
static void picker_open(app *a)
{
    msg_instructor m;
    memset(&m, 0, sizeof m);
    m.cmd = ICMD_LIST_RECORDINGS;
    send_replay(a, &m);
    hud_picker *p = &a->hud.picker;
    p->open = 1;
    p->waiting = 1;
    cl_client_recordings(a->cl, &a->rec_gen_asked);
    a->rec_asked = mono_now();
}

/* The picker's keys while it is open; every other key but F1 and F12 is swallowed.
 * Returns 1 when the key was taken. */
static int picker_key(app *a, int k)
{
    hud_picker *p = &a->hud.picker;
    if (!p->open)
        return 0;
    const msg_recording_list *l = cl_client_recordings(a->cl, NULL);
    int n = p->waiting ? 0 : l->n;
    picker_clamp(p, n); /* the list may have changed since the last frame */
    if (k == WK_ESCAPE || k == WK_LETTER('L')) {
        p->open = 0;
    } else if (k == WK_UP || k == WK_PAGE_UP) {
        p->sel -= k == WK_UP ? 1 : 10;
    } else if (k == WK_DOWN || k == WK_PAGE_DOWN) {
        p->sel += k == WK_DOWN ? 1 : 10;
    } else if (k == WK_HOME) {
        p->sel = 0;
    } else if (k == WK_END) {
        p->sel = n - 1;
    } else if (k == WK_ENTER) {
        if (p->waiting) {
            add_msg(a, 0.8f, 0.8f, 0.8f, "the list of recordings has not arrived yet");
        } else if (n == 0) {
            add_msg(a, 1, 0.7f, 0.4f, "no recording to open: the server's catalog is empty");
        } else {
            msg_instructor m;
            memset(&m, 0, sizeof m);
            m.cmd = ICMD_OPEN_RECORDING;
            m.arg = l->r[p->sel].id;
            send_replay(a, &m);
            add_msg(a, 0.8f, 0.9f, 1, "opening recording #%u (%.40s)", (unsigned)l->r[p->sel].id,
                    l->r[p->sel].scenario);
            p->open = 0;
        }
    } else if (k == WK_F1 || k == WK_F(12)) {
        return 0;
    }
    picker_clamp(p, n); /* never past the real entries */
    if (n > 0)
        a->rec_sel_id = l->r[p->sel].id;
    return 1;
}

/* The picker's rows when a new catalog arrives (the start times formatted once, not every
 * frame), the selection kept on the same recording, and a fresh list every few seconds. */
static void picker_update(app *a, double now)
{
    hud_picker *p = &a->hud.picker;
    uint32_t gen;
    const msg_recording_list *l = cl_client_recordings(a->cl, &gen);
    p->list = l;
    if (!p->open)
        return;
    if (gen != a->rec_gen) {
        a->rec_gen = gen;
        int sel = 0;
        for (int i = 0; i < l->n; i++) {
            time_t t = (time_t)l->r[i].start_unix_s;
            struct tm tm;
            if (!localtime_r(&t, &tm) ||
                strftime(p->when[i], sizeof p->when[i], "%Y-%m-%d %H:%M", &tm) == 0)
                snprintf(p->when[i], sizeof p->when[i], "-");
            if (l->r[i].id == a->rec_sel_id)
                sel = i;
        }
        p->sel = sel;
    }
    if (p->waiting && gen != a->rec_gen_asked)
        p->waiting = 0;
    picker_clamp(p, l->n);
    if (now - a->rec_asked >= PICKER_REFRESH_S) {
        msg_instructor m;
        memset(&m, 0, sizeof m);
        m.cmd = ICMD_LIST_RECORDINGS;
        send_replay(a, &m);
        a->rec_asked = now;
    }
}

/* The next listed session id above (dir > 0) or below the selected one; the selection
 * itself when there is none, so the picker never goes past the sessions that exist. */
static int session_step(app *a, int dir)
{
    const msg_session_list *sl = cl_client_sessions(a->cl, NULL);
    int cur = a->instructor_session, best = cur;
    for (int i = 0; i < sl->n; i++) {
        int id = (int)sl->s[i].session_id;
        if (dir > 0 && id > cur && (best == cur || id < best))
            best = id;
        if (dir < 0 && id < cur && (best == cur || id > best))
            best = id;
    }
    return best;
}

/* The admin's lobby (docs/client.md): the scenario library, Up/Down to choose, Enter to
 * open a session of it (its join codes are shown), J to watch the session opened last,
 * Esc to quit. Plain text on the HUD layer over an opaque panel the size of the window:
 * without it the pale grey lines stood on the sky and the ground grid behind (the first
 * file's line on the horizon could not be read). */
static void lobby_frame(app *a, int win_w, int win_h)
{
    const win_input *in = &a->in;
    double now = mono_now();
    if (a->lobby_asked == 0 || now - a->lobby_asked > 5.0) {
        msg_instructor m = {.cmd = ICMD_LIST_SCENARIOS, .crane = -1};
        cl_client_send_instructor(a->cl, &m);
        a->lobby_asked = now;
    }
    const msg_scenario_list *lib = cl_client_scenarios(a->cl, NULL);
    uint32_t gen;
    const msg_session_info *info = cl_client_session_info(a->cl, 0, &gen);
    for (int i = 0; i < in->n_pressed; i++) {
        int k = in->pressed[i];
        if (k == WK_ESCAPE) {
            win_request_close(a->win);
        } else if (k == WK_DOWN && lib->n > 0) {
            a->lobby_sel = (a->lobby_sel + 1) % lib->n;
        } else if (k == WK_UP && lib->n > 0) {
            a->lobby_sel = (a->lobby_sel + lib->n - 1) % lib->n;
        } else if (k == WK_ENTER && a->lobby_sel < lib->n) {
            msg_instructor m = {.cmd = ICMD_OPEN_SESSION, .crane = -1};
            snprintf(m.scenario, sizeof m.scenario, "%s", lib->e[a->lobby_sel].file);
            cl_client_send_instructor(a->cl, &m);
        } else if (k == WK_LETTER('J') && info) {
            msg_instructor m = {.cmd = ICMD_JOIN, .session_id = info->session_id, .crane = -1};
            cl_client_send_instructor(a->cl, &m);
        }
    }
    hud_batch_clear(a->batch);
    static const float panel[3] = {0.07f, 0.08f, 0.10f};
    hud_backdrop(a->batch, 0, 0, (float)win_w, (float)win_h, panel);
    const float white[4] = {1, 1, 1, 1}, dim[4] = {0.7f, 0.75f, 0.8f, 1},
                sel[4] = {1, 0.85f, 0.3f, 1};
    char line[200];
    float y = 40;
    hud_text(a->batch, 1, 20, y, white,
             "ADMIN  scenario library: Up/Down choose, Enter open a session, J watch it, Esc quit");
    y += 28;
    if (lib->n == 0)
        hud_text(a->batch, 1, 20, y, dim, "(the server's library is empty or not listed yet)");
    for (int i = 0; i < lib->n; i++, y += 22) {
        snprintf(line, sizeof line, "%s %-28s %s (%d crane%s)", i == a->lobby_sel ? ">" : " ",
                 lib->e[i].file, lib->e[i].name, lib->e[i].n_cranes,
                 lib->e[i].n_cranes == 1 ? "" : "s");
        hud_text(a->batch, 1, 20, y, i == a->lobby_sel ? sel : dim, line);
    }
    if (info) {
        y += 16;
        snprintf(line, sizeof line, "session %u  %s  join codes:", (unsigned)info->session_id,
                 info->scenario);
        hud_text(a->batch, 1, 20, y, white, line);
        for (int s = 0; s < info->n_seats; s++) {
            y += 22;
            snprintf(line, sizeof line, "  %-10s %-8s %s", proto_role_name(info->seat[s].role),
                     info->seat[s].crane[0] ? info->seat[s].crane : "", info->seat[s].code);
            hud_text(a->batch, 1, 20, y, white, line);
        }
    }
}

static void handle_keys(app *a)
{
    const win_input *in = &a->in;
    const cl_welcome *w = cl_client_welcome(a->cl);
    for (int i = 0; i < in->n_pressed; i++) {
        int k = in->pressed[i];
        if (w->role == ROLE_INSTRUCTOR && (picker_key(a, k) || ded_key(a, k)))
            continue;
        /* replay keys are replay_key's; the live ones are looked up without them */
        int act = input_action_for_key(k, in->shift, in->ctrl, w->role, 0, NULL);
        if (act == IA_QUIT) {
            win_request_close(a->win);
        } else if (act == IA_HELP) {
            a->hud.help = !a->hud.help;
        } else if (act == IA_LOG) {
            a->hud.log_open = !a->hud.log_open;
        } else if (act == IA_BRIEF) {
            a->hud.brief.open = !a->hud.brief.open;
            a->scene->show_target = a->hud.brief.open && a->scn->n_targets > 0 ? 0 : -1;
        } else if (act == IA_CHART) {
            a->hud.chartp.open = !a->hud.chartp.open;
        } else if (act == IA_HOOK_CAM && a->crane_shown >= 0) {
            /* Not F3/F4: those are the operator's chart and LMI key-switch (input_map.c). */
            a->hook_cam = !a->hook_cam;
        } else if (act == IA_LOOK_HOOK && a->cams.cam[a->cams.current].kind == GFX_CAM_CAB &&
                   !(w->role == ROLE_INSTRUCTOR && a->hud.replay.on)) {
            gfx_cam *cc = &a->cams.cam[a->cams.current];
            cc->look_hook = !cc->look_hook; /* look at the hook, and back along the boom */
            cc->yaw = cc->pitch = 0;
        } else if (act == IA_HEAD_HOME && a->cams.cam[a->cams.current].kind != GFX_CAM_FREE &&
                   !(w->role == ROLE_INSTRUCTOR && a->hud.replay.on)) {
            gfx_cam *cc = &a->cams.cam[a->cams.current];
            cc->yaw = cc->pitch = 0; /* head straight again */
        } else if (act == IA_UNITS) {
            a->hud.imperial = !a->hud.imperial;
        } else if (act == IA_CAMERA_NEXT || act == IA_CAMERA_PREV) {
            int n = a->cams.n;
            a->cams.current = (a->cams.current + (act == IA_CAMERA_PREV ? n - 1 : 1)) % n;
        } else if (act == IA_VANTAGE) {
            int want = k - WK_1, seen = 0;
            for (int c = 0; c < a->cams.n; c++)
                if (a->cams.cam[c].kind == GFX_CAM_VANTAGE && seen++ == want)
                    a->cams.current = c;
        } else if (act == IA_FREE_CAM) {
            a->cams.current = gfx_camlist_find(&a->cams, "free");
        } else if (act == IA_SHOT) {
            a->shot_req = 1; /* taken after drawing */
        } else if (act == IA_HALT) {
            a->switches ^= SIM_SW_HALT;
        } else if (act == IA_SIGNAL_CRANE) {
            /* all, then each crane in the scenario's order, then all again (MSG_SIGNAL's
             * crane byte, docs/protocol.md); one crane is all there is to choose from */
            if (a->scn->n_cranes >= 2)
                a->signal_to = a->signal_to + 1 >= a->scn->n_cranes ? -1 : a->signal_to + 1;
        } else if (w->role == ROLE_OPERATOR &&
                   input_map_switch_key(&a->map, k, a->switches) != a->switches) {
            a->switches = input_map_switch_key(&a->map, k, a->switches);
        } else if (w->role == ROLE_SIGNAL) {
            int sig = input_signal_for_key(k);
            if (sig >= 0) {
                int slowly = in->shift && sim_signal_is_motion(sig);
                int r = cl_client_send_signal_to(a->cl, sig, slowly, a->signal_to);
                if (r != 0)
                    add_msg(a, 1, 0.5f, 0.3f, "signal not sent: %s", cl_strerror(r));
            }
        } else if (w->role == ROLE_INSTRUCTOR) {
            if (replay_key(a, k))
                continue;
            msg_instructor m;
            memset(&m, 0, sizeof m);
            double ws = a->wind_mean, wd = a->wind_dir;
            if (act == IA_PAUSE) {
                /* The newest state's flag: the drawn view trails it by the interpolation
                 * delay. */
                const proto_state *ls = cl_client_latest(a->cl);
                m.cmd = (ls ? ls->paused : a->view.paused) ? ICMD_RESUME : ICMD_PAUSE;
                send_instr(a, &m);
            } else if (act == IA_RESET) {
                m.cmd = ICMD_RESET;
                send_instr(a, &m);
            } else if (act == IA_END) {
                /* ending a session throws everyone out of it: a second Ctrl+E confirms */
                double now = mono_now();
                if (a->end_armed > 0 && now - a->end_armed <= END_CONFIRM_S) {
                    a->end_armed = 0;
                    m.cmd = ICMD_END;
                    send_instr(a, &m);
                    add_msg(a, 1, 0.6f, 0.3f, "asked to end session %d", a->instructor_session);
                } else {
                    a->end_armed = now;
                    add_msg(a, 1, 0.9f, 0.3f,
                            "Ctrl+E again within 3 s ends session %d for everyone in it",
                            a->instructor_session);
                }
            } else if (act == IA_COLLAPSE) {
                a->hud.collapsed = !a->hud.collapsed;
            } else if (act == IA_MOVE_PANEL) {
                /* the LMI panel to its next place, off the pick-up area */
                hud_lmi_panel_next(a->hud.w, a->hud.h, &a->hud.panel_dx, &a->hud.panel_dy);
            } else if (act == IA_PICKER) {
                picker_open(a);
            } else if (act == IA_WIND_DOWN || act == IA_WIND_UP || act == IA_DIR_DOWN ||
                       act == IA_DIR_UP || act == IA_GUSTS) {
                if (act == IA_WIND_DOWN)
                    ws = fmax(0, ws - 2);
                if (act == IA_WIND_UP)
                    ws = ws + 2;
                if (act == IA_DIR_DOWN)
                    wd -= 15 * DEG;
                if (act == IA_DIR_UP)
                    wd += 15 * DEG;
                if (act == IA_GUSTS)
                    a->gusts = !a->gusts;
                m.cmd = ICMD_SET_WIND;
                /* Kept here at once, so a second press before the event adds to this one. */
                a->wind_mean = ws;
                a->wind_dir = wd;
                m.wind[0] = (float)ws;
                m.wind[1] = (float)wd;
                m.wind[2] = a->gusts ? (float)(0.3 * ws + 1.0) : 0.0f;
                m.wind[3] = 8.0f;
                send_instr(a, &m);
            } else if (act == IA_TURBULENCE) {
                /* Turbulence on the mean: 15 % of it plus 0.5 m/s (a gusty site), seeded by the
                 * press count so two presses give two different winds. */
                a->turbulence = !a->turbulence;
                m.cmd = ICMD_SET_GUST;
                m.gust_kind = PROTO_GUST_TURBULENCE;
                m.gust[0] = a->turbulence ? (float)(0.15 * a->wind_mean + 0.5) : 0.0f;
                m.arg = (uint64_t)(a->n_frames & 0xffff);
                send_instr(a, &m);
            } else if (act == IA_GUST_NOW) {
                /* A discrete gust now: half the mean plus 3 m/s, rising in 2 s, 8 s long. */
                m.cmd = ICMD_SET_GUST;
                m.gust_kind = PROTO_GUST_DISCRETE;
                m.gust[0] = (float)(0.5 * a->wind_mean + 3.0);
                m.gust[1] = 2.0f;
                m.gust[2] = 8.0f;
                send_instr(a, &m);
            } else if (act == IA_FAULT_SHIFT) {
                /* The faults of issue 15: the LMI reads 15 % high, the signal channel drops,
                 * the slew brake fails to hold. */
                static const uint8_t faults[3] = {FAULT_LMI_DRIFT, FAULT_SIGNAL_DROP,
                                                  FAULT_SLEW_BRAKE};
                m.cmd = ICMD_FAULT;
                m.fault = faults[k - WK_F(5)];
                m.value = m.fault == FAULT_LMI_DRIFT ? 15.0f : 0.0f;
                m.crane = (int8_t)(a->crane_shown < 0 ? 0 : a->crane_shown);
                m.announced = in->ctrl ? 1 : 0; /* Ctrl: the crew is told */
                send_instr(a, &m);
            } else if (act == IA_FAULT) {
                static const uint8_t faults[4] = {FAULT_HOIST_BRAKE, FAULT_SLEW_JAM, FAULT_LMI_FAIL,
                                                  FAULT_CLEAR};
                m.cmd = ICMD_FAULT;
                m.fault = faults[k - WK_F(5)];
                m.crane = (int8_t)(a->crane_shown < 0 ? 0 : a->crane_shown);
                m.announced = in->ctrl ? 1 : 0;
                send_instr(a, &m);
            } else if (act == IA_NEXT_CRANE && a->scn->n_cranes > 0) {
                a->crane_shown = (a->crane_shown + 1) % a->scn->n_cranes;
            } else if (act == IA_SESSION_UP || act == IA_SESSION_DOWN) {
                a->instructor_session = session_step(a, act == IA_SESSION_UP ? 1 : -1);
            } else if (act == IA_JOIN) {
                m.cmd = ICMD_JOIN;
                send_instr(a, &m);
                add_msg(a, 0.8f, 0.9f, 1, "asked to observe session %d", a->instructor_session);
            }
        }
    }
}

/* The instructor drags the LMI panel with the left button (press on it, move, release), so
 * that it does not cover the pick-up area; M puts it at its next place. Returns 1 while a
 * drag takes the mouse. */
static int handle_panel_drag(app *a, int win_w, int win_h)
{
    const win_input *in = &a->in;
    const cl_welcome *w = cl_client_welcome(a->cl);
    if (w->role != ROLE_INSTRUCTOR || !in->mouse_left) {
        a->panel_drag = 0;
        return 0;
    }
    if (!a->panel_drag && !a->mouse_left_prev) {
        float x, y, pw, ph;
        hud_lmi_panel_rect(&a->hud, &x, &y, &pw, &ph);
        a->panel_drag = in->mouse_x >= x && in->mouse_x < x + pw && in->mouse_y >= y &&
                        in->mouse_y < y + ph && !a->hud.picker.open && !a->hud.help;
    }
    if (!a->panel_drag)
        return 0;
    a->hud.panel_dx += (float)in->mouse_dx;
    a->hud.panel_dy += (float)in->mouse_dy;
    hud_lmi_panel_clamp(win_w, win_h, &a->hud.panel_dx, &a->hud.panel_dy);
    return 1;
}

/* A left click on the timeline's bar seeks there (instructors, replay sessions). */
static void handle_timeline_click(app *a, int win_w, int win_h)
{
    const win_input *in = &a->in;
    int press = in->mouse_left && !a->mouse_left_prev;
    a->mouse_left_prev = in->mouse_left;
    const cl_welcome *w = cl_client_welcome(a->cl);
    if (!press || w->role != ROLE_INSTRUCTOR || a->hud.picker.open || a->hud.help)
        return;
    double step;
    const msg_replay_status *rs = replay_now(a, &step);
    if (!rs)
        return;
    float x, y, bw, bh;
    hud_timeline_rect(win_w, win_h, &x, &y, &bw, &bh);
    if (in->mouse_x < x - 4 || in->mouse_x > x + bw + 4 || in->mouse_y < y - 12 ||
        in->mouse_y > y + bh + 12 || bw <= 0)
        return;
    double f = (in->mouse_x - x) / bw;
    f = f < 0 ? 0 : f > 1 ? 1 : f;
    replay_seek(a, rs, (double)rs->first_step + f * (double)(rs->last_step - rs->first_step));
}

static void handle_camera_input(app *a, double dt)
{
    gfx_cam *c = &a->cams.cam[a->cams.current];
    const win_input *in = &a->in;
    if (in->mouse_right) {
        double s = 0.004;
        if (c->kind == GFX_CAM_FREE || c->kind == GFX_CAM_FOLLOW) {
            c->yaw -= in->mouse_dx * s;
            c->pitch += in->mouse_dy * s;
        } else {
            c->yaw -= in->mouse_dx * s;
            c->pitch -= in->mouse_dy * s;
        }
        if (c->pitch > 89 * DEG)
            c->pitch = 89 * DEG;
        if (c->pitch < -89 * DEG)
            c->pitch = -89 * DEG;
    }
    if ((c->kind == GFX_CAM_FREE || c->kind == GFX_CAM_FOLLOW) && in->scroll != 0) {
        c->dist *= pow(0.88, in->scroll);
        if (c->dist < 2)
            c->dist = 2;
        if (c->dist > 1500)
            c->dist = 1500;
    }
    /* The cab and the vantage points: arrows turn the head (an instructor's arrows seek
     * in a replay); on a raised vantage point Left / Right walk along the edge instead
     * and Shift+arrows turn the head. */
    const cl_welcome *w = cl_client_welcome(a->cl);
    int arrows_free =
        !a->hud.picker.open && !a->ded_open && !(w->role == ROLE_INSTRUCTOR && a->hud.replay.on);
    if ((c->kind == GFX_CAM_CAB || c->kind == GFX_CAM_VANTAGE) && arrows_free) {
        int walks =
            c->kind == GFX_CAM_VANTAGE && !in->shift && gfx_vantage_platform(a->scn, c->index) >= 0;
        double turn = 60 * DEG * dt;
        if (walks) {
            double sp = 1.2 * dt; /* walking pace, m/s */
            if (in->down[WK_LEFT])
                c->walk += sp;
            if (in->down[WK_RIGHT])
                c->walk -= sp;
        } else {
            if (in->down[WK_LEFT])
                c->yaw += turn;
            if (in->down[WK_RIGHT])
                c->yaw -= turn;
        }
        if (in->down[WK_UP])
            c->pitch = fmin(c->pitch + turn, 89 * DEG);
        if (in->down[WK_DOWN])
            c->pitch = fmax(c->pitch - turn, -89 * DEG);
    }
    /* the picker and the deduction list have the arrows */
    if (c->kind == GFX_CAM_FREE && !a->hud.picker.open && !a->ded_open) {
        double sp = c->dist * 0.6 * dt;
        vec3 fwd = v3(-cos(c->yaw), -sin(c->yaw), 0), right = v3(sin(c->yaw), -cos(c->yaw), 0);
        if (in->shift) {
            if (in->down[WK_UP])
                c->target.z += sp;
            if (in->down[WK_DOWN])
                c->target.z -= sp;
        } else {
            if (in->down[WK_UP])
                c->target = gfx_v3add(c->target, gfx_v3scale(fwd, sp));
            if (in->down[WK_DOWN])
                c->target = gfx_v3add(c->target, gfx_v3scale(fwd, -sp));
        }
        if (in->down[WK_RIGHT])
            c->target = gfx_v3add(c->target, gfx_v3scale(right, sp));
        if (in->down[WK_LEFT])
            c->target = gfx_v3add(c->target, gfx_v3scale(right, -sp));
    }
}

/* A STOP-type signal is answered once the crane has stood still for SIGNAL_ANSWERED_S:
 * the banner then clears (a motion signal stands while it is given: the next signal
 * replaces it). */
#define SIGNAL_ANSWERED_S 1.5
static void signal_answered(app *a, int c)
{
    hud_info *h = &a->hud;
    int sig = h->signal[0] ? sim_signal_find(h->signal) : -1;
    if (sig != SIG_STOP && sig != SIG_EMERGENCY_STOP && sig != SIG_DOG_EVERYTHING)
        return;
    const crane_def *cd = &a->scn->cranes[c];
    int moving = 0;
    for (int i = 0; i < cd->n_axes; i++)
        moving |= fabs(a->view.qd[c][i]) > 1e-3;
    double now = mono_now();
    if (moving || a->still_since < h->signal_t)
        a->still_since = moving ? 0 : now;
    if (!moving && a->still_since > 0 && now - a->still_since >= SIGNAL_ANSWERED_S)
        clear_signal(a);
}

/* The load chart panel's readings for crane c: the hook's height above what is under it
 * (a roof, a pad, a truck bed; the water at sea), and the first hoist rope's pull per part of
 * line. */
static void chart_readings(app *a, int c, vec3 hook)
{
    const scenario *sc = a->scn;
    hud_chart *cp = &a->hud.chartp;
    int o = gfx_scene_surface_obstacle(sc, hook.x, hook.y, hook.z);
    double z = o >= 0             ? sc->obstacles[o].center.z + sc->obstacles[o].half.z
               : sc->deck.enabled ? GFX_SEA_Z
                                  : sc->ground_z;
    snprintf(cp->hook_over, sizeof cp->hook_over, "%s",
             o >= 0             ? sc->obstacles[o].id
             : sc->deck.enabled ? "water"
                                : "ground");
    cp->hook_above_m = hook.z - z;
    cp->parts = 0;
    cp->line_pull_n = 0;
    for (int r = 0; r < sc->n_ropes && r < a->view.n_ropes; r++)
        if (sc->ropes[r].kind == ROPE_HOIST && sc->ropes[r].crane == c) {
            cp->parts = sc->ropes[r].falls > 0 ? sc->ropes[r].falls : 1;
            cp->line_pull_n = a->view.tension_n[r] / cp->parts;
            break;
        }
}

/* The signal inset (docs/operating.md): for everyone but the signal persons, while a signal
 * stands and for SIGNAL_INSET_S after it came, the figure of the person who gave it, so
 * that its arm pose reads however far the viewer stands. */
static void signal_inset(app *a, int win_w, int win_h)
{
    hud_info *h = &a->hud;
    const cl_welcome *w = cl_client_welcome(a->cl);
    int on = w->role != ROLE_SIGNAL && h->signal[0] && a->signal_vantage >= 0 &&
             a->signal_vantage < a->scn->n_vantages && mono_now() - h->signal_t < SIGNAL_INSET_S;
    if (on)
        gfx_signal_inset_rect(win_w, win_h, h->inset[2] > 0, &h->sig_inset[0], &h->sig_inset[1],
                              &h->sig_inset[2], &h->sig_inset[3]);
    else
        h->sig_inset[2] = 0;
}

static void fill_hud(app *a, int ww, int wh, double fps)
{
    hud_info *h = &a->hud;
    const cl_stats *st = cl_client_stats(a->cl);
    const cl_welcome *w = cl_client_welcome(a->cl);
    h->w = ww;
    h->h = wh;
    h->scn = a->scn;
    h->view = &a->view;
    h->t = a->render_t;
    h->now = mono_now();
    h->fps = fps;
    h->paused = a->view.paused;
    h->camera = a->cams.cam[a->cams.current].name;
    h->rtt_ms = st->rtt_ms;
    h->link_loss_pct = st->snapshot_loss_pct;
    h->delay_ms = cl_interp_delay(cl_client_interp(a->cl)) * 1000.0;
    /* Snapshot rate over the last second. The server may thin snapshots out while nothing
     * moves (keep-alives), so a count cannot tell loss from idleness; the loss figure is the
     * share of snapshots the core had to drop (too old, missing baseline, undecodable). */
    double now = h->now;
    if (now - a->rate_t0 >= 1.0) {
        a->snap_rate = (double)(st->snapshots - a->rate_n0) / (now - a->rate_t0);
        a->rate_t0 = now;
        a->rate_n0 = st->snapshots;
    }
    h->snap_rate = a->snap_rate;
    uint64_t dropped = st->snapshots_old + st->snapshots_no_baseline + st->snapshots_bad;
    uint64_t total = st->snapshots + dropped;
    h->loss_pct = total > 0 ? 100.0 * (double)dropped / (double)total : 0;
    h->wind_mps = a->view.wind_mps;
    h->wind_dir_rad = a->view.wind_dir_rad;
    h->crane = a->crane_shown;
    h->halt_key = w->role == ROLE_OPERATOR;
    int c = a->crane_shown;
    if (c >= 0 && c < a->scn->n_cranes && c < a->view.n_cranes) {
        const scenario *sc = a->scn;
        const crane_def *cd = &sc->cranes[c];
        h->has_chart = cd->n_charts > 0;
        h->has_radius = cd->radius_axis >= 0 && cd->radius_axis < cd->n_axes &&
                        cd->axes[cd->radius_axis].kind == AXIS_REVOLUTE;
        h->has_slew = h->has_radius;
        h->radius_m = h->has_radius ? cl_view_radius(sc, &a->view, c, a->render_t) : 0;
        if (h->has_slew)
            h->slew_deg = fmod(fmod(a->view.q[c][cd->radius_axis] / DEG, 360.0) + 360.0, 360.0);
        h->capacity_pct = a->view.capacity_pct[c];
        /* the chart the crane's configuration selects: the operator's own knob at once,
         * the others' from the `switched` events */
        int own_c = w->role == ROLE_OPERATOR && w->crane == c;
        int chart = own_c && cd->n_charts > 1 ? ((a->switches & SIM_SW_CONFIG_ALT) ? 1 : 0)
                                              : a->chart_sel[c];
        if (chart < 0 || chart >= cd->n_charts)
            chart = 0;
        h->chartp.chart = chart;
        int row = h->has_chart ? hud_chart_row(&cd->charts[chart], h->radius_m) : -1;
        h->capacity_kg = row >= 0 ? cd->charts[chart].capacity_kg[row] : 0;
        if (h->has_chart && h->capacity_kg > 0) {
            h->load_kg = h->capacity_pct / 100.0 * h->capacity_kg; /* the LMI's own reading */
        } else {
            /* no chart (s3's rig): what the hoist ropes carry, as a load cell reads it */
            double t_n = 0;
            for (int r2 = 0; r2 < sc->n_ropes && r2 < a->view.n_ropes; r2++)
                if (sc->ropes[r2].kind == ROPE_HOIST && sc->ropes[r2].crane == c)
                    t_n += a->view.tension_n[r2];
            h->load_kg = t_n / sc->gravity + cd->additional_mass_kg;
        }
        /* At sea the ground of the scenario is the harbour bed: a hook's height means
         * something above the water line. */
        double ref = sc->deck.enabled ? GFX_SEA_Z : sc->ground_z;
        h->hook_ref = sc->deck.enabled ? "water" : "ground";
        vec3 hook = cl_view_hook(sc, &a->view, c, a->render_t);
        h->hook_z = hook.z - ref;
        chart_readings(a, c, hook);
        h->cutout = (a->view.crane_flags[c] & PROTO_CF_CUTOUT) != 0;
        h->warning = (a->view.crane_flags[c] & PROTO_CF_WARNING) != 0;
        int own = w->role == ROLE_OPERATOR && w->crane == c;
        h->halt =
            (a->view.crane_flags[c] & PROTO_CF_HALT) != 0 || (own && (a->switches & SIM_SW_HALT));
        h->lmi_state =
            hud_lmi_state_of(h->has_chart, h->warning, h->cutout,
                             own && (a->switches & SIM_SW_LMI_BYPASS) != 0, a->lmi_failed[c]);
        h->is_operator = own;
        h->switches = own ? a->switches : 0;
        h->has_heave = a->map.has_heave;
        h->has_config = a->map.has_config;
        h->has_fast = a->map.has_fast;
        snprintf(h->chart_id, sizeof h->chart_id, "%s",
                 cd->n_charts > 0
                     ? cd->charts[cd->n_charts > 1 && (a->switches & SIM_SW_CONFIG_ALT) ? 1 : 0].id
                     : "");
        h->has_trolley = h->has_boom = 0;
        h->chartp.boom_len_m = 0;
        for (int i = 0; i < cd->n_axes; i++) {
            const axis_def *ax = &cd->axes[i];
            if (ax->kind == AXIS_PRISMATIC && strcmp(ax->id, "trolley") == 0) {
                h->has_trolley = 1;
                h->trolley_m = a->view.q[c][i];
            } else if (ax->kind == AXIS_REVOLUTE && i != cd->radius_axis &&
                       strcmp(ax->id, "slew") != 0 && !h->has_boom) {
                /* boom angle above horizontal: from this joint's origin to the tip */
                xform f = sim_kin_frame_at(sc, c, a->view.q[c], a->render_t, i);
                vec3 tip = cl_view_tip(sc, &a->view, c, 0, a->render_t);
                vec3 d = gfx_v3sub(tip, f.p);
                h->boom_deg = atan2(d.z, sqrt(d.x * d.x + d.y * d.y)) / DEG;
                h->chartp.boom_len_m = sqrt(gfx_v3dot(d, d));
                h->has_boom = 1;
            }
        }
        signal_answered(a, c);
    }
    /* A signal person of two or more cranes: where the next signals go (Tab chooses). */
    h->signal_to[0] = '\0';
    if (w->role == ROLE_SIGNAL && a->scn->n_cranes >= 2)
        snprintf(h->signal_to, sizeof h->signal_to, "SIGNALS TO %s  (Tab)",
                 a->signal_to >= 0 && a->signal_to < a->scn->n_cranes
                     ? a->scn->cranes[a->signal_to].id
                     : "ALL CRANES");
    /* HORN and the cranes whose horn sounds (the operator's own at once, from the key). */
    int own_horn = w->role == ROLE_OPERATOR && input_map_horn(&a->map, &a->in);
    h->horn[0] = '\0';
    for (int k = 0; k < a->scn->n_cranes && k < SIM_MAX_CRANES; k++)
        if (a->horn_on[k] || (own_horn && k == w->crane))
            snprintf(h->horn + strlen(h->horn), sizeof h->horn - strlen(h->horn), "%s %s",
                     h->horn[0] ? "," : "HORN", a->scn->cranes[k].id);
    if (h->brief.open)
        hud_briefing_fill(&h->brief, a->scn, &a->view, c >= 0 ? c : 0, a->render_t);
    double step;
    const msg_replay_status *rs = replay_now(a, &step);
    hud_replay *r = &h->replay;
    r->on = rs != NULL;
    if (rs) {
        r->step = step;
        r->first = rs->first_step;
        r->last = rs->last_step;
        r->dt = rs->dt;
        r->speed = rs->speed;
        r->playing = rs->playing;
        r->divergences = rs->divergences;
        r->marks = cl_client_replay_marks(a->cl);
    }
    if (w->role == ROLE_INSTRUCTOR) {
        picker_update(a, now);
        /* The live sessions, refreshed every 2 s: the selected one with its scenario. */
        if (now - a->list_asked >= 2.0) {
            cl_client_request_list(a->cl);
            a->list_asked = now;
        }
        const msg_session_list *sl = cl_client_sessions(a->cl, NULL);
        const char *name = "?";
        int clients = 0, index = 0;
        for (int i = 0; i < sl->n; i++)
            if ((int)sl->s[i].session_id == a->instructor_session) {
                name = sl->s[i].scenario;
                clients = sl->s[i].clients;
                index = i + 1;
            }
        /* the session's id, and its place among the listed ones (ids have gaps) */
        snprintf(h->status, sizeof h->status, "session %d (%d of %d): %.24s (%d in) PgUp/PgDn, %s",
                 a->instructor_session, index, sl->n, name, clients,
                 rs         ? "Enter  L recordings"
                 : a->gusts ? "Enter  gusts on"
                            : "Enter  gusts off");
    } else
        h->status[0] = '\0';
}

/* What should sound this frame: the shown crane's LMI alarms, every crane's horn (horn events),
 * the motors at the speed of the fastest axis (a paused session is silent but for the
 * alarms). */
static void update_sound(app *a)
{
    snd_state st = {0};
    const hud_info *h = &a->hud;
    st.lmi_cutout = h->lmi_state == HUD_LMI_CUTOUT;
    st.lmi_warning = h->lmi_state == HUD_LMI_WARNING;
    st.horn = h->horn[0] != '\0'; /* any crane's horn, heard by the whole crew */
    int c = a->crane_shown;
    if (c >= 0 && c < a->scn->n_cranes && c < a->view.n_cranes && !a->view.paused) {
        const crane_def *cd = &a->scn->cranes[c];
        for (int i = 0; i < cd->n_axes; i++)
            if (cd->axes[i].v_max > 0)
                st.motor = fmax(st.motor, fabs(a->view.qd[c][i]) / cd->axes[i].v_max);
    }
    snd_update(a->snd, &st);
}

static void write_shot(app *a, const char *path, int fb_w, int fb_h, const gfx_camera *cam)
{
    size_t need = (size_t)fb_w * (size_t)fb_h * 3;
    uint8_t *buf = a->shot;
    if (!buf || need > a->shot_cap) {
        fprintf(stderr, "crane-client: screenshot buffer too small for %dx%d\n", fb_w, fb_h);
        return;
    }
    gfx_renderer_read(a->ren, fb_w, fb_h, buf);
    if (gfx_png_write(path, buf, fb_w, fb_h, 1) != 0) {
        fprintf(stderr, "crane-client: %s: cannot write the PNG\n", path);
        a->exit_status = APP_EXIT_RUNTIME;
        return;
    }
    char jpath[1024];
    snprintf(jpath, sizeof jpath, "%s.json", path);
    FILE *f = fopen(jpath, "w");
    if (f) {
        const hud_info *h = &a->hud;
        fprintf(f,
                "{\"t\":%.6f,\"tick\":%u,\"camera\":\"%s\",\"width\":%d,\"height\":%d,"
                "\"eye\":[%.4f,%.4f,%.4f],\"fwd\":[%.5f,%.5f,%.5f],\"fovy_deg\":%.3f,"
                "\"capacity_pct\":%.2f,\"cutout\":%d,\"warning\":%d,\"lmi\":\"%s\","
                "\"signal\":\"%s\",\"frames\":%d}\n",
                a->render_t, a->view.tick, a->cams.cam[a->cams.current].name, fb_w, fb_h,
                cam->eye.x, cam->eye.y, cam->eye.z, cam->fwd.x, cam->fwd.y, cam->fwd.z,
                cam->fovy_rad / DEG, h->capacity_pct, h->cutout, h->warning,
                hud_lmi_state_name(h->lmi_state), h->signal, a->n_frames);
        fclose(f);
    }
    if (!a->o->quiet)
        fprintf(stderr, "crane-client: wrote %s (%dx%d)\n", path, fb_w, fb_h);
}

static int cmp_float(const void *x, const void *y)
{
    float a = *(const float *)x, b = *(const float *)y;
    return (a > b) - (a < b);
}

/* CPU seconds used by the whole process so far: the frame loop and llvmpipe's threads. */
static double cpu_now(void)
{
    struct rusage ru;
    if (getrusage(RUSAGE_SELF, &ru) != 0)
        return 0;
    return (double)ru.ru_utime.tv_sec + (double)ru.ru_utime.tv_usec * 1e-6 +
           (double)ru.ru_stime.tv_sec + (double)ru.ru_stime.tv_usec * 1e-6;
}

static void print_stats(app *a)
{
    if (a->o->quiet || a->n_frames == 0)
        return;
    int n = a->n_frames < FRAME_SAMPLES ? a->n_frames : FRAME_SAMPLES;
    qsort(a->frame_ms, (size_t)n, sizeof(float), cmp_float);
#define SINCE(t) ((t) > 0 ? ((t)-a->t_start) * 1000.0 : -1.0)
    fprintf(stderr,
            "crane-client: frames=%d frame_ms_p50=%.2f frame_ms_p95=%.2f "
            "connect_to_first_frame_ms=%.0f msaa=%d startup_ms display=%.0f window=%.0f "
            "renderer=%.0f warm_up=%.0f font=%.0f welcome=%.0f first_snapshot=%.0f "
            "first_frame=%.0f first_frame_mono_s=%.6f frame_cpu_ms=%.2f\n",
            a->n_frames, a->frame_ms[n / 2], a->frame_ms[(n * 95) / 100], SINCE(a->t_first_frame),
            a->ren ? gfx_renderer_samples(a->ren) : 0, SINCE(a->t_display), SINCE(a->t_window),
            SINCE(a->t_renderer), SINCE(a->t_warm), SINCE(a->t_font), SINCE(a->t_welcome),
            SINCE(a->t_snapshot), SINCE(a->t_first_frame), a->t_first_frame,
            a->n_frames > 1 ? (cpu_now() - a->cpu_first_frame) * 1000.0 / (a->n_frames - 1) : 0.0);
#undef SINCE
}

static int end_status(cl_client *cl)
{
    switch (cl_client_state(cl)) {
    case CL_STATE_REJECTED: {
        const msg_reject *r = cl_client_reject(cl);
        fprintf(stderr, "crane-client: rejected: %s\n", r ? r->text : cl_client_reason(cl));
        return APP_EXIT_REJECTED;
    }
    case CL_STATE_TIMED_OUT:
        fprintf(stderr, "crane-client: timeout: %s\n", cl_client_reason(cl));
        return APP_EXIT_TIMEOUT;
    case CL_STATE_CLOSED:
        fprintf(stderr, "crane-client: connection closed: %s\n", cl_client_reason(cl));
        return APP_EXIT_CLOSED;
    default:
        return -1;
    }
}

static int connection_ended(cl_client *cl)
{
    cl_state st = cl_client_state(cl);
    return st == CL_STATE_REJECTED || st == CL_STATE_TIMED_OUT || st == CL_STATE_CLOSED;
}

/* What the helper thread does while the main thread sets up the window: bake the font,
 * then service the connection until told to stop (or the connection ends). */
typedef struct {
    app *a;
    atomic_int stop;
    int font_rc;
    char font_err[256];
} setup_job;

/* Notes when the welcome and the first snapshot arrived (start-up figures). */
static void note_progress(app *a)
{
    double now = mono_now();
    if (!a->t_welcome && cl_client_state(a->cl) == CL_STATE_JOINED)
        a->t_welcome = now;
    if (!a->t_snapshot && cl_client_stats(a->cl)->snapshots > 0)
        a->t_snapshot = now;
}

static void *setup_thread(void *p)
{
    setup_job *job = p;
    app *a = job->a;
    job->font_rc = hud_font_load(&a->font, NULL, job->font_err, sizeof job->font_err);
    a->t_font = mono_now();
    a->snd = snd_create(a->o->mute, a->o->quiet); /* opening a device can take a while */
    while (!atomic_load(&job->stop)) {
        cl_client_service(a->cl, 1);
        note_progress(a);
        if (connection_ended(a->cl))
            break; /* rejected, timed out or closed: the main loop reports it */
    }
    return NULL;
}

int windowed_run(const app_options *o)
{
    static app A;
    app *a = &A;
    memset(a, 0, sizeof *a);
    a->o = o;
    a->t_start = mono_now();
    a->exit_status = APP_EXIT_OK;
    tzset(); /* the recording picker's local times: read the zone once, before the loop */
    char err[512];
    int ww = o->width > 0 ? o->width : 1280, wh = o->height > 0 ? o->height : 720;
    /* No display: fail before anyone in the session sees us join. */
    if (win_init(err, sizeof err) != 0) {
        fprintf(stderr, "crane-client: %s\n", err);
        return APP_EXIT_RUNTIME;
    }
    a->t_display = mono_now();
    if (cl_client_create(&(cl_config){.host = o->host,
                                      .port = o->port,
                                      .code = o->code,
                                      .name = o->name ? o->name : default_name(),
                                      .interp_delay_s = o->delay_s},
                         &a->cl, err, sizeof err) != 0) {
        fprintf(stderr, "crane-client: %s\n", err);
        win_terminate();
        return APP_EXIT_TIMEOUT;
    }
    static setup_job job;
    memset(&job, 0, sizeof job);
    job.a = a;
    atomic_init(&job.stop, 0);
    pthread_t helper;
    int helper_running = pthread_create(&helper, NULL, setup_thread, &job) == 0;
    if (!helper_running) { /* no thread: bake the font here; the connection waits */
        job.font_rc = hud_font_load(&a->font, NULL, job.font_err, sizeof job.font_err);
        a->t_font = mono_now();
        a->snd = snd_create(o->mute, o->quiet);
    }

    a->win = win_create(&(win_config){.width = ww,
                                      .height = wh,
                                      .fullscreen = o->fullscreen,
                                      .vsync = o->screenshot_path ? 0 : 1,
                                      .title = "crane-client"},
                        err, sizeof err);
    a->t_window = mono_now();
    if (a->win) {
        /* --msaa: not given (0) automatic, 0 (-1 here) off, N samples */
        a->ren = gfx_renderer_create(o->msaa == 0  ? -1
                                     : o->msaa < 0 ? 0
                                                   : o->msaa,
                                     err, sizeof err);
        a->t_renderer = mono_now();
    }
    if (a->ren) {
        int fw, fh, w2, h2;
        win_size(a->win, &w2, &h2, &fw, &fh);
        gfx_renderer_warm_up(a->ren, fw, fh);
        a->t_warm = mono_now();
    }
    if (helper_running) {
        atomic_store(&job.stop, 1);
        pthread_join(helper, NULL);
    }
    if (job.font_rc != 0)
        fprintf(stderr, "crane-client: %s; the HUD has no text\n", job.font_err);
    if (!a->win) {
        fprintf(stderr, "crane-client: %s\n", err);
        a->exit_status = APP_EXIT_RUNTIME;
        goto done;
    }
    a->scene = calloc(1, sizeof *a->scene);
    a->batch = calloc(1, sizeof *a->batch);
    if (o->screenshot_path) {
        int fw, fh, w2, h2;
        win_size(a->win, &w2, &h2, &fw, &fh);
        a->shot_cap = (size_t)(fw > ww ? fw : ww) * (size_t)(fh > wh ? fh : wh) * 3;
        a->shot = malloc(a->shot_cap);
    }
    if (!a->ren || !a->scene || !a->batch || (o->screenshot_path && !a->shot)) {
        fprintf(stderr, "crane-client: renderer: %s\n", a->ren ? "out of memory" : err);
        a->exit_status = APP_EXIT_RUNTIME;
        goto done;
    }
    gfx_renderer_set_font(a->ren, &a->font);
    a->batch->font = &a->font;
    if (!o->quiet)
        fprintf(stderr, "crane-client: renderer %s\n", gfx_renderer_info(a->ren));
    /* until the welcome: the sky, the ground and the status line */
    a->scene->ground = 1;
    a->scene->signal = -1;
    a->scene->hide_vantage = -1;
    double last = mono_now(), fps = 0, avg_dt = 0.02, shot_due = -1;
    while (!win_should_close(a->win)) {
        double t_frame = mono_now();
        int lobby_drawn = 0; /* this frame is the admin's lobby */
        double dt = t_frame - last;
        last = t_frame;
        if (dt > 0 && dt < 1)
            avg_dt = avg_dt * 0.95 + 0.05 * dt;
        fps = avg_dt > 0 ? 1.0 / avg_dt : 0;
        win_poll(a->win, &a->in);
        cl_client_service(a->cl, 0);
        note_progress(a);
        int st = a->ended ? -1 : end_status(a->cl);
        if (st >= 0) {
            a->exit_status = st;
            /* A server that stopped answering leaves its last state on screen, with the
             * reason, until the window is closed; a reject or a close ends at once. */
            if (st != APP_EXIT_TIMEOUT || !a->have_view)
                break;
            a->ended = 1;
        }
        if (cl_client_state(a->cl) == CL_STATE_JOINED) {
            const cl_welcome *w = cl_client_welcome(a->cl);
            if (!a->built || w->session_id != a->session_id)
                build_scene(a);
            catch_up(a); /* before the events after it */
            msg_event e;
            while (cl_client_next_event(a->cl, &e))
                on_event(a, &e);
            roster_update(a);
            if (cl_client_view(a->cl, &a->view, &a->render_t) == 0)
                a->have_view = 1;
        }
        int win_w, win_h, fb_w, fb_h;
        win_size(a->win, &win_w, &win_h, &fb_w, &fb_h);
        gfx_camera cam = {.eye = v3(30, -30, 20),
                          .fwd = gfx_v3norm(v3(-1, 1, -0.5)),
                          .up = v3(0, 0, 1),
                          .fovy_rad = 50 * DEG,
                          .znear = 0.2,
                          .zfar = 3000};
        int session_frame = a->built && a->have_view && !cl_client_in_lobby(a->cl);
        if (session_frame) {
            handle_keys(a);
            if (handle_panel_drag(a, win_w, win_h))
                a->mouse_left_prev = a->in.mouse_left; /* not a click on the timeline */
            else
                handle_timeline_click(a, win_w, win_h);
            handle_camera_input(a, dt);
            const cl_welcome *w = cl_client_welcome(a->cl);
            if (w->role == ROLE_OPERATOR && w->crane >= 0) {
                crane_input ci;
                memset(&ci, 0, sizeof ci);
                input_map_levers(&a->map, &a->in, &ci);
                a->switches = input_map_switch_pad(&a->map, &a->in, a->switches);
                /* The horn sounds while the key (or button) is held, as a real horn does. */
                ci.switches = a->switches | (input_map_horn(&a->map, &a->in) ? SIM_SW_HORN : 0u);
                cl_client_set_input(a->cl, &ci);
            }
            if (a->in.gamepad && a->map.pad_camera_button >= 0 &&
                a->in.pad_pressed[a->map.pad_camera_button])
                a->cams.current = (a->cams.current + 1) % a->cams.n;
            if (a->in.gamepad && a->map.pad_units_button >= 0 &&
                a->in.pad_pressed[a->map.pad_units_button])
                a->hud.imperial = !a->hud.imperial;
            const gfx_cam *gc = &a->cams.cam[a->cams.current];
            a->scene->hide_vantage = gc->kind == GFX_CAM_VANTAGE ? gc->index : -1;
            gfx_scene_update(a->scene, a->scn, &a->view, a->render_t);
            cam = gfx_cam_compute(gc, a->scn, &a->view, a->render_t);
            fill_hud(a, win_w, win_h, fps);
            update_sound(a);
            /* the deduction list takes the top right, where the insets stand */
            if (a->hook_cam && a->crane_shown >= 0 && !a->ded_open)
                gfx_hook_inset_rect(win_w, win_h, &a->hud.inset[0], &a->hud.inset[1],
                                    &a->hud.inset[2], &a->hud.inset[3]);
            else
                a->hud.inset[2] = 0;
            signal_inset(a, win_w, win_h);
            if (a->ded_open)
                a->hud.sig_inset[2] = 0;
            hud_draw(a->batch, &a->hud);
            ded_draw(a, win_w, win_h);
            if (a->ended) {
                const float red[4] = {1, 0.3f, 0.2f, 1};
                hud_text(a->batch, 1, 20, 70, red, cl_client_reason(a->cl));
            }
        } else if (cl_client_state(a->cl) == CL_STATE_JOINED && cl_client_in_lobby(a->cl)) {
            lobby_frame(a, win_w, win_h);
            lobby_drawn = 1;
        } else {
            hud_batch_clear(a->batch);
            const float c[4] = {1, 1, 1, 1};
            char line[160];
            snprintf(line, sizeof line, "connecting to %s:%u ...", o->host, (unsigned)o->port);
            hud_text(a->batch, 1, 20, 40, c, line);
        }
        gfx_renderer_draw(a->ren, a->scene, &cam, fb_w, fb_h, a->batch, win_w, win_h);
        if (session_frame && a->hud.inset[2] > 0 && win_w > 0 && win_h > 0) {
            /* the hook camera over the picture, in framebuffer pixels */
            gfx_camera hc = gfx_camera_hook(a->scn, a->crane_shown, &a->view, a->render_t);
            double sx = (double)fb_w / win_w, sy = (double)fb_h / win_h;
            gfx_renderer_draw_inset(a->ren, a->scene, &hc, (int)(a->hud.inset[0] * sx),
                                    (int)(a->hud.inset[1] * sy), (int)(a->hud.inset[2] * sx),
                                    (int)(a->hud.inset[3] * sy), fb_w, fb_h);
        }
        if (session_frame && a->hud.sig_inset[2] > 0 && win_w > 0 && win_h > 0) {
            /* the signal person as the viewer would see them through binoculars */
            gfx_camera sc = gfx_camera_signal(a->scn, a->signal_vantage, cam.eye);
            double sx = (double)fb_w / win_w, sy = (double)fb_h / win_h;
            gfx_renderer_draw_inset(a->ren, a->scene, &sc, (int)(a->hud.sig_inset[0] * sx),
                                    (int)(a->hud.sig_inset[1] * sy),
                                    (int)(a->hud.sig_inset[2] * sx),
                                    (int)(a->hud.sig_inset[3] * sy), fb_w, fb_h);
        }
        if (shot_due > 0 && mono_now() >= shot_due) {
            write_shot(a, o->screenshot_path, fb_w, fb_h, &cam);
            break;
        }
        if (a->shot_req && a->built) {
            /* F12: a user's screenshot (allocates, but only on that key press) */
            char name[64];
            snprintf(name, sizeof name, "crane-shot-%d.png", ++a->shot_count);
            size_t need = (size_t)fb_w * (size_t)fb_h * 3;
            if (need > a->shot_cap) {
                free(a->shot);
                a->shot = malloc(need);
                a->shot_cap = a->shot ? need : 0;
            }
            write_shot(a, name, fb_w, fb_h, &cam);
            a->shot_req = 0;
        }
        win_swap(a->win);
        double t_done = mono_now();
        if (session_frame && a->t_first_frame == 0) {
            /* the first frame of the session is on screen (swapped) */
            a->t_first_frame = t_done;
            a->cpu_first_frame = cpu_now();
            if (o->screenshot_path && shot_due < 0)
                shot_due = a->t_first_frame + o->after_s;
        }
        /* The lobby has no snapshots, so no session frame: its --screenshot counts from its
         * own first frame on screen, or it would wait for ever. */
        if (lobby_drawn && o->screenshot_path && shot_due < 0)
            shot_due = t_done + o->after_s;
        if (a->t_first_frame > 0) {
            a->frame_ms[a->n_frames % FRAME_SAMPLES] = (float)((t_done - t_frame) * 1000.0);
            a->n_frames++;
        }
        if (o->duration_s > 0 && a->t_joined > 0 && t_done - a->t_joined >= o->duration_s)
            break; /* --duration: S seconds after the join */
        /* wait for the network rather than spin: up to the rest of a 1/120 s frame */
        double spent = mono_now() - t_frame;
        int wait_ms = (int)((1.0 / 120.0 - spent) * 1000.0);
        if (wait_ms > 0 && !o->screenshot_path)
            cl_client_service(a->cl, wait_ms);
    }
done:
    print_stats(a);
    if (a->cl) {
        cl_client_disconnect(a->cl, 200);
        cl_client_destroy(a->cl);
    }
    gfx_renderer_destroy(a->ren);
    free(a->scene);
    free(a->batch);
    free(a->shot);
    hud_font_free(&a->font);
    snd_destroy(a->snd);
    win_destroy(a->win);
    return a->exit_status;
}
