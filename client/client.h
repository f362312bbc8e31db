/*
 * client.h: the public interface of client/, the client core that the headless bot
 * (crane-client --headless), the windowed client (client_gfx) and bench_net's load
 * generator use.
 *
 * The core joins a session (ENet connect, MSG_HELLO, MSG_WELCOME or MSG_REJECT), keeps
 * the snapshot ring that resolves delta baselines, feeds an interpolation buffer, sends an
 * operator's lever frames at the input rate (with the last PROTO_INPUT_REDUNDANCY frames
 * repeated), acknowledges snapshots as a viewer, and queues the session's events with
 * duplicate and gap detection. It reads the monotonic clock (or the caller's clock) but no
 * files; writing CSV and JSON lines is a separate, optional part (cl_format.c).
 *
 * Rules that hold for every function here:
 *  - Single-threaded: a cl_client and everything it returns belong to the thread that
 *    created it.
 *  - Functions that can fail return 0 or a negative CL_E* code (cl_strerror()).
 *  - Nothing allocates after cl_client_create(): service, sampling and sending work in
 *    fixed buffers (ENet allocates its own packets).
 *  - Untrusted bytes from the network never crash the core: a message that does not decode
 *    is dropped and counted in cl_stats.
 */
#ifndef CRANE_CLIENT_H
#define CRANE_CLIENT_H

#include "protocol.h"
#include "sim.h"

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------------------------------
 * Errors
 */
#define CL_ERRORS(X)                                                                               \
    X(CL_OK, 0, "success")                                                                         \
    X(CL_EINVAL, -1, "invalid argument")                                                           \
    X(CL_ENOMEM, -2, "out of memory")                                                              \
    X(CL_ENET, -3, "network setup failed")                                                         \
    X(CL_ERESOLVE, -4, "cannot resolve host")                                                      \
    X(CL_ESTATE, -5, "not possible in the client's current state")                                 \
    X(CL_EROLE, -6, "not allowed for this role")                                                   \
    X(CL_ESEND, -7, "send failed")                                                                 \
    X(CL_ENODATA, -8, "no snapshot yet")                                                           \
    X(CL_EPROTO, -9, "protocol error")

enum {
#define CL_ERR_ENUM(name, val, text) name = val,
    CL_ERRORS(CL_ERR_ENUM)
#undef CL_ERR_ENUM
};

/* Static text for a CL_E* code (never NULL). */
const char *cl_strerror(int err);

/* ------------------------------------------------------------------------------------------
 * Snapshot ring: the last CL_RING_CAP decoded states by tick, the baselines that delta
 * snapshots refer to. Caller-allocated; no allocation.
 */
#define CL_RING_CAP 64

typedef struct {
    proto_state st[CL_RING_CAP];
    int used[CL_RING_CAP];
    int next; /* slot the next put overwrites (oldest first) */
} cl_ring;

void cl_ring_clear(cl_ring *r);
/* Stores a copy of st, replacing the oldest entry (or the entry with the same tick). */
void cl_ring_put(cl_ring *r, const proto_state *st);
/* The stored state of this tick, or NULL. The pointer is valid until the next put. */
const proto_state *cl_ring_find(const cl_ring *r, uint32_t tick);

/* ------------------------------------------------------------------------------------------
 * Interpolation buffer and server clock (cl_interp.c). Views are kept with their server
 * time (tick * dt). The render time is the estimated server time now minus a delay that
 * adapts to the snapshot interval and the arrival jitter:
 *     delay = max(delay_min, 2 * interval + 2 * jitter)
 * Between the two views around the render time the state is interpolated linearly
 * (orientations by normalised lerp); past the newest it is extrapolated with the rates for
 * at most extrap_max seconds and then held. While the newest view is paused the server
 * time stands at that view's and the render time goes up to it and holds it.
 */
#define CL_INTERP_CAP 32

typedef struct {
    proto_view view[CL_INTERP_CAP]; /* ring, oldest at (head - count) */
    double server_t[CL_INTERP_CAP];
    int head, count;
    double delay_min, extrap_max;
    /* clock: offset = local arrival time - server time, tracked towards its low envelope */
    int have_clock;
    double offset;
    double jitter;   /* RFC 3550-style mean |transit difference| (s) */
    double interval; /* mean server-time interval between accepted snapshots (s) */
    double last_arrival, last_server_t;
    double last_render; /* render time never goes back, not even after a clock resync */
    double delay;       /* the delay in use (s; 0: none yet), following its target */
    double last_now;    /* local time of the last sample */
    uint32_t resyncs;
    /* samples taken, and those past the newest view (extrapolated, or held at its limit):
     * what a viewer sees of loss and late snapshots */
    uint64_t samples, extrapolated;
} cl_interp;

/* delay_min_s <= 0: 0.1 s; extrap_max_s < 0: 0.25 s (0 disables extrapolation). */
void cl_interp_init(cl_interp *ip, double delay_min_s, double extrap_max_s);
/* Drops every view and the clock (after a reconnect or a reset). */
void cl_interp_clear(cl_interp *ip);
/* A clock sample without a view (e.g. the welcome's tick at its arrival). */
void cl_interp_clock(cl_interp *ip, double server_t, double arrival_t);
/* Adds a view of server time server_t that arrived at local time arrival_t (s). A view
 * not newer than the newest one is ignored (returns 0 then, 1 when added). The first view
 * after a paused one resynchronises the clock. */
int cl_interp_push(cl_interp *ip, const proto_view *v, double server_t, double arrival_t);
/* Replaces the newest view by v when its server time is server_t (the server changed its
 * state without advancing the tick: a pause, a wind change while paused). Not a clock
 * sample. Returns 1 when replaced, 0 when there is no view of that time. */
int cl_interp_replace(cl_interp *ip, const proto_view *v, double server_t);
/* Estimated server time at local time now (s); 0 before any clock sample. While the
 * newest view is paused it is at most that view's time (the server's clock stands still). */
double cl_interp_server_now(const cl_interp *ip, double now);
/* The current interpolation delay (s). */
double cl_interp_delay(const cl_interp *ip);
/* Fills *out with the state at the render time for local time now and *render_t (may be
 * NULL) with that server time. Returns 0, or CL_ENODATA when no view is buffered. The
 * state's `n_*` counts and tick are the newer view's. */
int cl_interp_sample(cl_interp *ip, double now, proto_view *out, double *render_t);
/* Interpolates between views a (time ta) and b (time tb) at time t, or extrapolates from b
 * when t > tb (by at most extrap_max). Pure; exposed for tests and the renderer. */
void cl_interp_blend(const proto_view *a, double ta, const proto_view *b, double tb, double t,
                     double extrap_max, proto_view *out);

/* ------------------------------------------------------------------------------------------
 * The client.
 */
typedef enum {
    CL_STATE_CONNECTING = 0, /* ENet connect under way, or hello sent, no answer yet */
    CL_STATE_JOINED = 1,     /* welcome received; snapshots flow */
    CL_STATE_REJECTED = 2,   /* MSG_REJECT received (cl_client_reject()) */
    CL_STATE_TIMED_OUT = 3,  /* no welcome, or no snapshot, within the timeouts */
    CL_STATE_CLOSED = 4,     /* the server disconnected us, or the connection failed */
} cl_state;

const char *cl_state_name(cl_state s);

/* Configuration; zero means default (sokol style). Strings are copied. */
typedef struct {
    const char *host;          /* required: name or address */
    uint16_t port;             /* 0: PROTO_DEFAULT_PORT */
    const char *code;          /* join code (may be NULL with manual_hello) */
    const char *name;          /* display name; NULL: "headless" */
    int manual_hello;          /* 1: do not send MSG_HELLO on connect (tests send their own) */
    double input_hz;           /* operator input rate; 0: the welcome's tick rate (60) */
    double welcome_timeout_s;  /* 0: 5 s. The join ends after this long without hearing
                                * from the server, or after 6 times it in all */
    double snapshot_timeout_s; /* 0: 5 s without a snapshot after the welcome */
    double interp_delay_s;     /* minimum interpolation delay; 0: 0.1 s */
    double extrapolate_s;      /* extrapolation limit; 0: 0.25 s; negative: none */
    /* Local clock in seconds; NULL: CLOCK_MONOTONIC. */
    double (*clock)(void *user);
    void *clock_user;
    /* A session run faster than real time (crane-server --time-scale N): the client's
     * clock (the monotonic one, or the caller's) runs N times as fast, so the input rate,
     * the ACKs and the interpolation keep their meaning in session time, and the waits for
     * the network are divided by N. The timeouts above stay in wall seconds. 0: 1. */
    double time_scale;
} cl_config;

/* What the welcome said, in host types. Valid once the state is CL_STATE_JOINED. */
typedef struct {
    uint32_t client_id;
    proto_role role;
    int crane; /* operator: crane index; else -1 */
    uint32_t session_id;
    int tick_hz, snapshot_hz;
    double dt;      /* physics step (s): server time of tick k is k * dt */
    uint32_t tick;  /* the session tick when we joined */
    double arrival; /* local clock when it arrived (s) */
} cl_welcome;

/* Counters; everything the core dropped is counted here. */
typedef struct {
    uint64_t packets_in, packets_out;
    uint64_t snapshots, snapshots_old, snapshots_no_baseline, snapshots_bad, snapshots_full;
    /* Snapshots of the newest tick again: keep-alives while paused (the tick stands still),
     * a few with a state that changed in place (the pause itself, a wind set while paused),
     * which replaces the newest. Not counted in `snapshots`. */
    uint64_t snapshots_same_tick;
    uint64_t snapshot_bytes, snapshot_bytes_max;
    uint64_t events, events_dup, events_gap, events_bad, events_dropped;
    uint64_t messages_bad, messages_unknown;
    uint64_t inputs_sent, acks_sent, signals_sent;
    uint64_t wire_bytes_in, wire_bytes_out; /* ENet's totals (UDP payload) */
    uint32_t rtt_ms;
    /* Snapshots lost on the way from the server, from the gaps in their sequence byte:
     * over the last CL_LOSS_WINDOW snapshots received (%), and in all since the join
     * (snapshots_lost of snapshot_seq_span sent after the first one received). */
    double snapshot_loss_pct;
    uint64_t snapshots_lost, snapshot_seq_span;
    uint32_t newest_tick;
} cl_stats;

#define CL_LOSS_WINDOW 128

typedef struct cl_client cl_client;

/* Creates a client and starts connecting (non-blocking; progress happens in
 * cl_client_service()). Allocates everything the client will need. On success *out owns
 * the client (free with cl_client_destroy()); on failure returns a CL_E* code and writes a
 * message into err (errlen bytes, always terminated; err may be NULL). */
int cl_client_create(const cl_config *cfg, cl_client **out, char *err, size_t errlen);
/* Disconnects (a polite ENet disconnect, flushed, without waiting) and frees. Accepts NULL. */
void cl_client_destroy(cl_client *cl);

/* Pumps the network for up to timeout_ms (0: just what is waiting): handles every received
 * message, sends the operator's input when due, checks the timeouts. Returns 0, or a
 * negative code on a local failure; the session's fate is in cl_client_state(). */
int cl_client_service(cl_client *cl, int timeout_ms);
/* The client's UDP socket descriptor, for a caller that waits on many clients at once
 * (poll/epoll: when it is readable, call cl_client_service()); -1 if there is none. The
 * descriptor stays the same for the client's life. Never read from it directly. */
int cl_client_socket(const cl_client *cl);
/* Asks the server to close the connection, and services up to timeout_ms for it to. */
void cl_client_disconnect(cl_client *cl, int timeout_ms);

cl_state cl_client_state(const cl_client *cl);
/* Why the client stopped, for messages: the reject text, "no welcome within 5 s", ... */
const char *cl_client_reason(const cl_client *cl);
/* The reject, or NULL when none was received. */
const msg_reject *cl_client_reject(const cl_client *cl);
/* The welcome, or NULL before it. */
const cl_welcome *cl_client_welcome(const cl_client *cl);
/* What the server said a joining client had missed (MSG_CATCH_UP, right after each
 * welcome into a session: the signal in force, the targets done), or NULL before it came.
 * The session's events after it bring the changes. */
const msg_catch_up *cl_client_catch_up(const cl_client *cl);
/* The session's scenario (from the welcome), or NULL before it. */
const scenario *cl_client_scenario(const cl_client *cl);
const cl_stats *cl_client_stats(const cl_client *cl);
/* The session's roster as last sent by the server (n = 0 before the first); *generation
 * (may be NULL) counts the rosters received, so a caller can tell when it changed. */
const msg_roster *cl_client_roster(const cl_client *cl, uint32_t *generation);
/* The last session list the server sent (an instructor asks with cl_client_request_list());
 * n = 0 before the first. *generation (may be NULL) counts the lists received. */
const msg_session_list *cl_client_sessions(const cl_client *cl, uint32_t *generation);
/* In a replay session: the newest replay status (where the replay is, its speed, whether
 * it plays), or NULL in a live session; *generation (may be NULL) counts those received. */
const msg_replay_status *cl_client_replay_status(const cl_client *cl, uint32_t *generation);
/* The replay's timeline marks (n = 0 in a live session). */
const msg_replay_marks *cl_client_replay_marks(const cl_client *cl);
/* The replay's recorded deductions with their words (the server sends them once, with the
 * marks, to every client joining a replay session), or NULL until they came and in a live
 * session. Valid until the next cl_client_service(). */
const msg_replay_deductions *cl_client_replay_deductions(const cl_client *cl);
/* The last catalog of recordings the server sent (an instructor asks with
 * cl_client_send_instructor(ICMD_LIST_RECORDINGS)); n = 0 before the first. */
const msg_recording_list *cl_client_recordings(const cl_client *cl, uint32_t *generation);
/* The admin (joined with the admin code, docs/server.md): 1 while in the lobby (session
 * 0, no scenario: cl_client_scenario() is an empty one, no snapshots come). */
int cl_client_in_lobby(const cl_client *cl);
/* The last scenario library the server sent (the admin asks with ICMD_LIST_SCENARIOS);
 * n = 0 before the first. */
const msg_scenario_list *cl_client_scenarios(const cl_client *cl, uint32_t *generation);
/* The newest MSG_SESSION_INFO of a session (sent with every session list, and to the admin
 * for a session it opened, with the join codes), or NULL. session_id 0: the newest of
 * any session. *generation (may be NULL) counts the infos received. */
const msg_session_info *cl_client_session_info(const cl_client *cl, uint32_t session_id,
                                               uint32_t *generation);
/* Asks the server for its session list (instructors only; others are ignored by it). */
int cl_client_request_list(cl_client *cl);
/* Local clock (s), the one the client uses. */
double cl_client_now(const cl_client *cl);

/* Operator: the lever frame to send from now on (copied). CL_EROLE for other roles,
 * CL_ESTATE before the welcome. Values outside [-1, 1] are clamped, NaN becomes 0. The
 * server applies it when it arrives; frames queued with cl_client_queue_input() and not yet
 * applied are dropped. */
int cl_client_set_input(cl_client *cl, const crane_input *in);
/* Operator: the lever frame meant for the step from world tick `tick` on (the snapshots'
 * ticks), sent at the next input time as a ticked INPUT (docs/protocol.md 4.4): the server
 * applies it at that tick however early it came, and releases the levers at a tick that no
 * frame was sent for (after a 250 ms grace). A caller that knows its levers ahead (a script)
 * queues them ahead; at most CL_INPUT_PLAN frames wait to be sent, and the server takes a
 * frame at most its deadman time (250 ms; N s at --time-scale N > 1) ahead of its tick.
 * Ticks must not decrease from one call to the next. Returns 0, CL_EINVAL (a tick before
 * the previous one's, or CL_INPUT_PLAN frames unsent), CL_EROLE, CL_ESTATE. */
int cl_client_queue_input(cl_client *cl, const crane_input *in, uint32_t tick);
#define CL_INPUT_PLAN 256
/* Signal person: sends a hand signal (sim_signal number) to every crane. */
int cl_client_send_signal(cl_client *cl, int signal, int move_slowly);
/* As cl_client_send_signal, to the crane of index `crane` of the session's scenario only
 * (a lift director signalling one crane of a tandem lift), or to every crane with -1.
 * CL_EINVAL for a crane the scenario does not have. */
int cl_client_send_signal_to(cl_client *cl, int signal, int move_slowly, int crane);
/* Instructor: sends a command. */
int cl_client_send_instructor(cl_client *cl, const msg_instructor *m);
/* Sends raw bytes (tests: forged or malformed messages). reliable selects an ENet reliable
 * packet; channel is PROTO_CH_*. Allowed in any state once ENet is connected. */
int cl_client_send_raw(cl_client *cl, int channel, const void *data, size_t len, int reliable);

/* Takes the oldest queued event (returns 1), or returns 0 when the queue is empty. Events
 * are queued in arrival order, duplicates (seq not above the last one) already dropped. */
int cl_client_next_event(cl_client *cl, msg_event *out);

/* The newest decoded snapshot state, or NULL. Valid until the next service call. */
const proto_state *cl_client_latest(const cl_client *cl);
/* Estimated current server time (s), monotonic; 0 before the welcome. It stands still
 * while the session is paused. */
double cl_client_server_time(cl_client *cl);
/* The interpolated view at the current render time. Returns 0, or CL_ENODATA. */
int cl_client_view(cl_client *cl, proto_view *out, double *render_t);
/* The interpolation buffer (delay, jitter), read-only. */
const cl_interp *cl_client_interp(const cl_client *cl);

/* ------------------------------------------------------------------------------------------
 * Derived quantities and output formats (cl_format.c): the crane-sim CSV columns and
 * JSON-lines events, computed from a view.
 */

/* Hook position of crane c in a view: the body hung from the crane's first hoist rope, or
 * tip 0 when no body hangs there. t is the server time (a moving deck). */
vec3 cl_view_hook(const scenario *s, const proto_view *v, int crane, double t);
/* Operating radius of crane c: horizontal distance of tip 0 from the radius axis. */
double cl_view_radius(const scenario *s, const proto_view *v, int crane, double t);

/* A load hung from the hooks of two or more cranes (a tandem lift): what each crane
 * carries of it, and its tilt. */
typedef struct {
    int load;                         /* its body index */
    double share_n[SIM_MAX_CRANES];   /* the upward pull of the crane's slings on it (N) */
    double share_pct[SIM_MAX_CRANES]; /* the same in % of its weight (m g) */
    double tilt_deg;                  /* its longest axis against the horizontal, >= 0 */
} cl_share;
/* The first load of the scenario that slings from two or more cranes' hooks hold, from
 * what a client has: the rope tensions and the bodies' poses of the view. Each sling pulls
 * along the line between its two attachment points; a crane's share is the sum of the
 * vertical components of its slings to the load (so a beam hanging still on two hooks
 * shares its weight in the ratio of the lever arms). Returns 0, or -1 when no load is
 * hung from two cranes (out untouched). */
int cl_view_share(const scenario *s, const proto_view *v, cl_share *out);
/* World position of tip `tip` of crane c. */
vec3 cl_view_tip(const scenario *s, const proto_view *v, int crane, int tip, double t);

/* CSV header: t, per crane C.radius_m C.capacity_pct C.hook_x C.hook_y C.hook_z, per rope
 * R.tension_n, per load L.x L.y L.z (the crane-sim columns), then the crane-sim extras (per
 * crane one column per axis, per load L.vx L.vy L.vz L.yaw_deg, per hook H.x H.y H.z),
 * mono_s, the local CLOCK_MONOTONIC time of the row, and view_tick, the tick of the newest
 * snapshot the row's state comes from (t past view_tick x dt: extrapolated). Returns 0 or -1
 * on a stream error. */
int cl_csv_header(FILE *f, const scenario *s);
/* One row of a view at server time t, written at local time mono_s. No allocation. */
int cl_csv_row(FILE *f, const scenario *s, const proto_view *v, double t, double mono_s);
/* One event as a JSON line: {"seq":N,"tick":N,"t":S,"type":"...","a":"...","b":"...",...}
 * with the type's extra fields (common's sim_event_json(), the table in docs/crane-sim.md);
 * dt converts the tick to seconds. Returns 0 or -1 on a stream error. */
int cl_event_json(FILE *f, const msg_event *e, double dt);

#ifdef __cplusplus
}
#endif
#endif
