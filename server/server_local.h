/*
 * server_local.h: internals shared by the files of server/. No other folder includes it
 * (the unit tests in tests/unit/test_server.c do, to test the socket-free logic).
 *
 * The layering, bottom up:
 *   sv_codes.c    join-code specs and random codes
 *   sv_limiter.c  per-source token buckets (the ENet intercept's flood filter), and the
 *                 failed-join limiter
 *   sv_cookie.c   the cookies of the handshake before ENet's connect (libsodium)
 *   sv_input.c    operator input: authority, staleness, deadman, faults -> world_inputs
 *   sv_session.c  one scenario: world, seats, members, tick, snapshots, events; it
 *                 reaches the clients' connections through its sv_session_link, which
 *                 sv_server.c fills in, so it calls nothing in sv_server.c
 *   sv_server.c   clients, handshake, message dispatch, sessions
 *   sv_udp.c      batched UDP under ENet (sendmmsg/recvmmsg in place of ENet's socket calls)
 *   sv_pool.c     ENet's allocator: free lists of small blocks
 *   sv_net.c      ENet host and libuv loop: with sv_udp.c and sv_pool.c, the only files
 *                 that see ENet
 * Everything above sv_net.c talks to the network through sv_transport and takes the time
 * as an argument (milliseconds), so it runs in tests without sockets or clocks.
 */
#ifndef CRANE_SERVER_LOCAL_H
#define CRANE_SERVER_LOCAL_H

#include "assess.h"
#include "protocol.h"
#include "record.h"
#include "server.h"
#include "sim.h"

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

/* ------------------------------------------------------------------------------------------
 * Limits and timings.
 */
#define SV_RING 64 /* snapshots kept per session for delta baselines */
/* A client that has acknowledged the session's current state (nothing changed since)
 * gets a snapshot at most this often instead of at its snapshot rate. */
#define SV_IDLE_SNAPSHOT_MS 250
#define SV_MAX_SEATS (SIM_MAX_CRANES + 3)
#define SV_MAX_MEMBERS PROTO_MAX_ROSTER /* clients per session (the roster lists them all) */
#define SV_OBSERVER_PLACES 8
#define SV_HELLO_TIMEOUT_MS 5000
#define SV_DEADMAN_MS 250
#define SV_BAD_LIMIT 50 /* more bad messages than this within SV_BAD_WINDOW_MS: kick */
#define SV_BAD_WINDOW_MS 10000
#define SV_FAULT_CREEP 0.05 /* hoist lever while FAULT_HOIST_BRAKE is active */
#define SV_MAX_WAITING_DATA (16 * 1024)

/* Errors of the server's setup functions. */
#define SV_ERRORS(X)                                                                               \
    X(SV_OK, 0, "success")                                                                         \
    X(SV_EINVAL, -1, "invalid argument")                                                           \
    X(SV_ENOMEM, -2, "out of memory")                                                              \
    X(SV_ESCENARIO, -3, "bad scenario")                                                            \
    X(SV_ECODES, -4, "bad join code specification")                                                \
    X(SV_ENET, -5, "network failure")                                                              \
    X(SV_ERANDOM, -6, "no random numbers")                                                         \
    X(SV_EIO, -7, "cannot read or write a file")

enum {
#define SV_ERR_ENUM(name, val, text) name = val,
    SV_ERRORS(SV_ERR_ENUM)
#undef SV_ERR_ENUM
};
const char *sv_strerror(int err);

/* ------------------------------------------------------------------------------------------
 * Join codes (sv_codes.c).
 */
#define SV_MAX_CODE_SPECS (SV_MAX_SEATS)

typedef struct {
    proto_role role;
    char crane[SIM_ID_LEN]; /* operator seats: the crane id, "" when not given */
    char code[PROTO_CODE_LEN + 1];
} sv_code_spec;

#define SV_CODE_CHARS 8     /* characters of a random code (40 bits) */
#define SV_CODE_ALPHABET 32 /* letters and digits without 0, O, 1, I */

/* Parses "ROLE[:CRANE]=CODE,..." (roles operator, signal, instructor, observer; codes of at
 * most PROTO_CODE_LEN characters, at least 4 of them [0-9A-Za-z], dashes between; no
 * role+crane twice, no code twice as sv_codes_equal() compares). Fills out[0..*n). Returns
 * 0, or SV_ECODES with a message naming the bad item in err. */
int sv_codes_parse(const char *spec, sv_code_spec *out, int max, int *n, char *err, size_t errlen);

/* Splits the admin=CODE item off a --codes spec (sv_args.c): admin gets its code ("" when
 * there is none), rest the other items in order (for sv_codes_parse; "" when none). Returns
 * 0, or SV_ECODES with a message in err (a bad or second admin code). */
int sv_args_split_admin(const char *spec, char *rest, size_t restlen,
                        char admin[PROTO_CODE_LEN + 1], char *err, size_t errlen);

/* A random code from getrandom(): SV_CODE_CHARS characters of the alphabet, a dash in the
 * middle ("7KQ2-HXM9"). Returns 0 or SV_ERANDOM. */
int sv_codes_random(char out[PROTO_CODE_LEN + 1]);

/* 1 when the text is a well-formed code (see sv_codes_parse). */
int sv_codes_valid(const char *code);
/* The code as it is compared: upper case, without dashes and spaces. */
void sv_codes_canonical(const char *code, char out[PROTO_CODE_LEN + 1]);
/* 1 when two codes are the same code (canonical forms equal and not empty). */
int sv_codes_equal(const char *a, const char *b);

/* ------------------------------------------------------------------------------------------
 * Flood filter (sv_limiter.c): a fixed table of token buckets, one per source key (IPv4
 * address and port), 4-way set associative with least-recently-used replacement. An evicted
 * source comes back with a full bucket, so a flood of many sources can only make the filter
 * more lenient towards real clients, never starve them. No allocation per datagram.
 */
#define SV_LIMITER_SLOTS 1024
#define SV_LIMITER_WAYS 4

typedef struct {
    uint64_t key;
    double tokens;
    uint64_t last_ms;
    int used;
} sv_bucket;

typedef struct {
    double rate;  /* tokens per second; 0 = everything passes */
    double burst; /* bucket size */
    uint64_t passed, dropped;
    sv_bucket b[SV_LIMITER_SLOTS];
} sv_limiter;

void sv_limiter_init(sv_limiter *l, double rate, double burst);
/* 1 when a datagram from `key` at time now_ms may pass (and takes a token), 0 to drop. */
int sv_limiter_allow(sv_limiter *l, uint64_t key, uint64_t now_ms);

/* ------------------------------------------------------------------------------------------
 * Failed-join limiter (sv_limiter.c), per IPv4 address and per server. An address's first
 * SV_JOIN_FREE wrong codes cost nothing; each further one makes it wait SV_JOIN_BACKOFF_MS,
 * doubling, and the SV_JOIN_BAN_AFTER-th bans it for SV_JOIN_BAN_MS (so does every wrong
 * code after that). The whole server accepts SV_JOIN_SERVER_RATE wrong codes a second
 * (burst SV_JOIN_SERVER_BURST); while that budget is spent, addresses with a wrong code on
 * record are refused unheard, and clean addresses are still heard (a crew's first join
 * never waits for an attacker). Records are forgotten SV_JOIN_FORGET_MS after an address's
 * last wrong code; SV_JOIN_SLOTS addresses are remembered (4-way sets, least recently
 * wrong replaced). No allocation; the caller passes the time in.
 */
#define SV_JOIN_SLOTS 4096
#define SV_JOIN_WAYS 4
#define SV_JOIN_FREE 3
#define SV_JOIN_BACKOFF_MS 1000
#define SV_JOIN_BAN_AFTER 9
#define SV_JOIN_BAN_MS (15u * 60u * 1000u)
#define SV_JOIN_FORGET_MS (60u * 60u * 1000u)
#define SV_JOIN_SERVER_RATE 1.0
#define SV_JOIN_SERVER_BURST 30.0
#define SV_JOIN_LOG_MS 10000

enum { SV_JOIN_OK = 0, SV_JOIN_BACKOFF, SV_JOIN_BANNED, SV_JOIN_SERVER_BUSY };

typedef struct {
    uint32_t ip;
    uint32_t fails;    /* wrong codes on record; 0: the slot is free */
    uint64_t last_ms;  /* the last wrong code */
    uint64_t until_ms; /* refused unheard until then */
} sv_join_record;

typedef struct {
    double tokens; /* the server's budget of wrong codes */
    uint64_t last_ms;
    uint64_t wrong, refused, bans; /* since the start (stats) */
    uint64_t logged_wrong, logged_refused, next_log_ms;
    sv_join_record r[SV_JOIN_SLOTS];
} sv_join_limiter;

void sv_limiter_join_init(sv_join_limiter *l);
/* Before a code from ip is looked at: SV_JOIN_OK to look, else why it is refused unheard
 * (counted) with *wait_ms until the address may try again. */
int sv_limiter_join_check(sv_join_limiter *l, uint32_t ip, uint64_t now_ms, uint64_t *wait_ms);
/* A code from ip was wrong (a join code, or any other code that is checked the same way:
 * call this for each). Returns how long the address now waits (0: none). */
uint64_t sv_limiter_join_wrong(sv_join_limiter *l, uint32_t ip, uint64_t now_ms);
/* At most one line every SV_JOIN_LOG_MS to log, when something was counted since the last. */
void sv_limiter_join_report(sv_join_limiter *l, uint64_t now_ms, FILE *log);

/* ------------------------------------------------------------------------------------------
 * Cookies of the handshake before ENet's connect (sv_cookie.c, docs/protocol.md §2.1): a
 * keyed hash of a source's IPv4 address (network order), UDP port (host order) and time
 * window. A cookie made at time t verifies until the end of the next window: for
 * SV_COOKIE_WINDOW_MS to twice that.
 */
#define SV_COOKIE_WINDOW_MS 10000u

typedef struct {
    unsigned char key[16]; /* crypto_shorthash_KEYBYTES */
} sv_cookie_key;

/* A random key (libsodium). Returns 0 or SV_ERANDOM. */
int sv_cookie_init(sv_cookie_key *k);
/* The cookie of a source in window number `window` (now_ms / SV_COOKIE_WINDOW_MS). */
uint32_t sv_cookie_at(const sv_cookie_key *k, uint32_t ip, uint16_t port, uint64_t window);
/* The cookie to send a source now. */
uint32_t sv_cookie_make(const sv_cookie_key *k, uint32_t ip, uint16_t port, uint64_t now_ms);
/* 1 when cookie is the source's in this window or the one before, else 0. */
int sv_cookie_check(const sv_cookie_key *k, uint32_t ip, uint16_t port, uint32_t cookie,
                    uint64_t now_ms);

/* ------------------------------------------------------------------------------------------
 * Batched UDP under ENet (sv_udp.c): ENet's enet_socket_send() and enet_socket_receive() are
 * defined there, so for the attached socket sends queue until sv_udp_flush() (one sendmmsg()
 * per SV_UDP_SEND_BATCH datagrams) and receives come from one recvmmsg() per batch. Only
 * the loop's thread may call these.
 */
typedef struct {
    uint64_t sends, send_calls;       /* datagrams queued; sendmmsg() calls */
    uint64_t send_errors;             /* datagrams the kernel refused (lost) */
    uint64_t receives, receive_calls; /* datagrams handed to ENet; recvmmsg() calls */
    uint64_t skipped;                 /* datagrams too long for ENet's buffer, dropped */
} sv_udp_stats_t;

/* Asks for `want` bytes of kernel receive and send buffer on fd. Returns the receive buffer
 * the kernel granted (bytes, as it accounts them), or -1 when it does not say. */
int sv_udp_set_buffers(int fd, int want);
/* Datagrams the kernel dropped on fd because its receive buffer was full, since it was
 * opened; -1 when the kernel does not say (SO_MEMINFO). */
long long sv_udp_kernel_drops(int fd);
/* Batches the socket fd from now on (-1 or another socket: nothing is batched). */
void sv_udp_attach(int fd);
/* Flushes, then stops batching (datagrams received but not yet read are dropped). */
void sv_udp_detach(void);
/* Sends everything queued. Call after every ENet call that may send. */
void sv_udp_flush(void);
/* 1 when datagrams received in a batch wait for ENet to read them. */
int sv_udp_pending(void);
/* Counters since the start; sends == 0 after ENet has sent means ENet's calls did not come
 * here (a libenet built without interposable symbols). */
const sv_udp_stats_t *sv_udp_stats(void);

/* ------------------------------------------------------------------------------------------
 * Operator input per crane (sv_input.c).
 */
enum {
    SV_FAULT_HOIST_BRAKE = 1u << 0,
    SV_FAULT_SLEW_JAM = 1u << 1,
    SV_FAULT_LMI_FAIL = 1u << 2,
    SV_FAULT_SIGNAL_DROP = 1u << 3, /* signals do not reach this crane's operator */
    SV_FAULT_SLEW_BRAKE = 1u << 4,  /* a released slew lever creeps on */
};
#define SV_FAULT_SLEW_CREEP 0.03 /* slew lever while FAULT_SLEW_BRAKE and it is released */
#define SV_SLEW_RELEASED 0.01    /* a slew lever within this of 0 is released */

/* Ticked input (docs/protocol.md 4.4): frames wait in a ring per crane until their tick. A
 * frame holds SV_INPUT_GRACE_MS of session time past its tick; at a tick later than that with
 * no newer frame due, the levers go to neutral (the deadman, by the tick). A frame may be meant
 * for at most the deadman time (deadman_ms) ahead of the tick it arrives at, so a station that
 * stops keeps its crane moving no longer than an unticked one would. */
#define SV_INPUT_QUEUE 256
#define SV_INPUT_GRACE_MS 250

typedef struct {
    uint32_t tick;
    uint32_t switches;
    int16_t lever[SIM_MAX_AXES];
} sv_input_frame;

typedef struct {
    int n_axes;
    int hoist_axis;    /* first AXIS_HOIST, or -1 */
    int slew_axis;     /* first AXIS_REVOLUTE, or -1 */
    int operator_slot; /* client slot of the operator, or -1 */
    int ever_operated; /* an operator has held the seat (a loss then halts the crane) */
    int halted;        /* operator lost: SIM_SW_HALT until the seat is re-taken */
    int have_seq;
    uint32_t last_seq;
    int armed;   /* input seen since the operator joined: the deadman watches */
    int deadman; /* tripped: levers neutral until input resumes */
    uint64_t last_input_ms;
    uint64_t deadman_ms; /* SV_DEADMAN_MS, times --time-scale (sv_session_tick sets it) */
    uint32_t ahead_ticks; /* deadman_ms in world ticks: how far ahead a ticked frame may be */
    double lever[SIM_MAX_AXES]; /* held lever state from the newest frame */
    uint32_t switches;
    unsigned faults; /* SV_FAULT_* */
    double lmi_drift_pct; /* FAULT_LMI_DRIFT's error (%), re-applied after a reset */
    double slew_last; /* the sign of the last slew lever that moved it (+1 / -1) */
    /* Ticked frames: ticked = 1 while the levers come from one (the deadman then goes by the
     * tick: cur_tick + grace), have_tick once a ticked frame was taken (last_tick: the newest
     * one's tick, queued or applied), and the frames not yet due, oldest first. */
    int ticked, have_tick;
    uint32_t cur_tick, last_tick;
    /* Since the operator joined: ticked frames taken from the queue, those taken after their
     * tick had passed (they came late), and the latest one's lateness (ticks). Logged when the
     * operator leaves. */
    uint64_t n_due, n_late;
    uint32_t late_max;
    int q_head, q_n;
    sv_input_frame queue[SV_INPUT_QUEUE];
} sv_crane_ctl;

/* Results of sv_input_apply(). */
typedef struct {
    int applied; /* frames newer than the last applied one (ticked: taken into the queue) */
    int stale;   /* frames at or before it (redundant copies, duplicates, reordering) */
    int invalid; /* frames with a lever of -32768; ticked: meant for a tick before the
                  * previous frame's */
    int dropped; /* ticked frames not taken, a resend may bring them: the queue was full, or
                  * the frame was further ahead than the deadman time (and those after it) */
    uint32_t switches_before; /* the switches before this message (compare: changed?) */
} sv_input_result;

/* What sv_input_due() did (bits). */
enum { SV_DUE_APPLIED = 1, SV_DUE_DEADMAN = 2 };

void sv_input_init(sv_crane_ctl *c, const crane_def *cd);
/* The k-th switch that differs between before and after as "name=state" ("heave=crane",
 * "lmi_bypass=on"; names as in docs/script-format.md) into out; returns 0 when there is no
 * k-th change. The horn is none of them: its changes are PEV_HORN events. */
int sv_input_switch_text(uint32_t before, uint32_t after, int k, char *out, size_t cap);
/* A new operator took the seat at now_ms: sequence numbers start over, HALT clears. */
void sv_input_operator_joined(sv_crane_ctl *c, int slot, uint64_t now_ms);
/* The operator left: the crane halts (brakes) and the levers go neutral. */
void sv_input_operator_left(sv_crane_ctl *c);
/* Applies a decoded input message from the crane's operator, which arrived at now_ms with the
 * world at tick now_tick. Frames without ticks set the levers at once (and drop any ticked
 * frames still waiting); ticked ones wait for their tick (sv_input_due()). Returns SV_EINVAL
 * (nothing applied) when n_axes does not match, else 0 and the counts in *res. */
int sv_input_apply(sv_crane_ctl *c, const msg_input *m, uint64_t now_ms, uint32_t now_tick,
                   sv_input_result *res);
/* Before the step from world tick `tick`: takes the ticked frames due by then (the newest sets
 * the levers and switches; *switches_before gets the switches before them), then trips the
 * deadman when the levers come from a ticked frame more than grace_ticks old. Returns
 * SV_DUE_* bits: APPLIED when a frame was taken, DEADMAN when it tripped (once). */
int sv_input_due(sv_crane_ctl *c, uint32_t tick, uint32_t grace_ticks, uint32_t *switches_before);
/* The deadman at now_ms: returns 1 once when it trips (no input for c->deadman_ms from an
 * operator who has sent some, while the levers come from a frame without a tick), 0 otherwise. */
int sv_input_deadman(sv_crane_ctl *c, uint64_t now_ms);
/* The crane's input for the next step: held levers, faults, HALT. */
void sv_input_fill(const sv_crane_ctl *c, crane_input *out);

/* ------------------------------------------------------------------------------------------
 * The catalog of recordings (sv_catalog.c, the only file that includes sqlite3.h): one row
 * per recording in DATA_DIR/catalog.sqlite3. The interface is small on purpose, so that a
 * fleet of servers could later share another database behind it. One connection per
 * sv_catalog; the loop's thread only. A crane-server --list-recordings in another process
 * reads while a server writes (WAL journal, busy timeout).
 */
typedef enum {
    SV_REC_RUNNING = 0,       /* being recorded by a live process (pid) */
    SV_REC_COMPLETED = 1,     /* closed; the lift was completed */
    SV_REC_NOT_COMPLETED = 2, /* closed; the session ended without completing the lift */
    SV_REC_INCOMPLETE = 3,    /* the recording process died: the file ends at its last flush */
} sv_rec_result;

#define SV_CATALOG_FILE "catalog.sqlite3"

typedef struct {
    int64_t id;                /* catalog id, from 1 (0 before sv_catalog_begin) */
    int64_t parent_id;         /* branch: the recording it started from, 0 none */
    uint32_t session_id;
    char scenario[SIM_NAME_LEN]; /* the scenario's name */
    char scenario_path[256];
    char file[512];            /* the recording's path */
    int64_t start_unix_ms, end_unix_ms; /* end 0 while running */
    double duration_s;         /* simulated time recorded */
    char seats[512];           /* who held which seat: "operator C1: Ann; signal: Bo, Cy" */
    sv_rec_result result;
    int collisions, lmi_warnings, lmi_cutouts;
    int64_t bytes;
    int64_t pid;               /* the process recording it (SV_REC_RUNNING) */
    double score;              /* the assessment's score, NaN when not assessed (yet) */
    int passed;                /* 1: the score passes */
    int deductions;            /* how many deductions (sv_catalog_deductions lists them) */
} sv_rec_entry;

/* One deduction of a recording's assessment, as the catalog keeps it. */
typedef struct {
    uint64_t tick;         /* the step (replay time = tick x dt) */
    double t;              /* s */
    char kind[SIM_ID_LEN]; /* assess_kind_name() */
    double points;
    char text[AS_TEXT_LEN];
} sv_rec_deduction;

typedef struct sv_catalog sv_catalog;

/* Opens (creating when missing) DATA_DIR/catalog.sqlite3; the directory must exist.
 * Returns 0, or SV_EIO with "PATH: what" in err. */
int sv_catalog_open(sv_catalog **out, const char *data_dir, char *err, size_t errlen);
void sv_catalog_close(sv_catalog *c); /* accepts NULL */
/* Adds e as a new row (its id is ignored) and sets e->id. Returns 0 or SV_EIO. */
int sv_catalog_begin(sv_catalog *c, sv_rec_entry *e);
/* Rewrites every field of row e->id. Returns 0, SV_EINVAL (no such row) or SV_EIO. */
int sv_catalog_update(sv_catalog *c, const sv_rec_entry *e);
/* Row `id` into *out. Returns 0, SV_EINVAL (no such row) or SV_EIO. */
int sv_catalog_get(sv_catalog *c, int64_t id, sv_rec_entry *out);
/* Every row in id order into a malloc'd array (*out, *n; free() it). Returns 0 or SV_EIO. */
int sv_catalog_list(sv_catalog *c, sv_rec_entry **out, int *n);
/* Prints rows as a table (one header line, one line a row) or, json = 1, as one JSON array
 * (keys as the fields above, result as "running", "completed", "not_completed",
 * "incomplete"). */
void sv_catalog_print(FILE *out, const sv_rec_entry *rows, int n, int json);
/* "running", "completed", ... */
const char *sv_catalog_result_name(sv_rec_result r);
/* Replaces the deductions of recording `id` with d[0..n) (one transaction). Returns 0,
 * SV_EINVAL or SV_EIO. */
int sv_catalog_set_deductions(sv_catalog *c, int64_t id, const sv_rec_deduction *d, int n);
/* The deductions of recording `id` in tick order into a malloc'd array (*out, *n; free()
 * it; NULL and 0 when there are none). Returns 0 or SV_EIO. */
int sv_catalog_deductions(sv_catalog *c, int64_t id, sv_rec_deduction **out, int *n);

/* ------------------------------------------------------------------------------------------
 * The network as the server logic sees it (sv_net.c fills it; tests put in a fake).
 * Slots are client slots 0..max_clients-1 (ENet peer indices).
 */
typedef struct {
    void *ctx;
    /* Sends a copy of buf on channel (PROTO_CH_CONTROL reliable, PROTO_CH_STATE
     * unreliable). Returns 0 or -1. */
    int (*send)(void *ctx, int slot, int channel, const uint8_t *buf, size_t len);
    /* Disconnects after the queued data went out. */
    void (*disconnect)(void *ctx, int slot);
    /* Round-trip time in ms (0 when unknown). */
    uint32_t (*rtt_ms)(void *ctx, int slot);
} sv_transport;

/* ------------------------------------------------------------------------------------------
 * Sessions (sv_session.c).
 */
/* What a session asks of the server that holds it: the clients' connections. sv_server.c
 * fills it in when it takes a session (sv_server_create, sv_server_add_session), so
 * sv_session.c calls nothing in sv_server.c. A zeroed link (a session no server holds
 * yet) sends nothing and leaves clients where they are. The loop's thread only. */
typedef struct {
    void *ctx; /* the server */
    /* Sends a copy of buf to the client at slot on channel (PROTO_CH_CONTROL reliable,
     * PROTO_CH_STATE unreliable). Returns 0 or -1; counts nothing. */
    int (*send)(void *ctx, int slot, int channel, const uint8_t *buf, size_t len);
    /* Sends MSG_REJECT(reason, text) and disconnects the client once it went out; it leaves
     * this session's members (announce: role_left/operator_lost and a roster to the rest). */
    void (*reject)(void *ctx, int slot, int reason, const char *text, int announce);
    /* The admin at slot leaves the session it watched for the lobby (a welcome to session 0);
     * the caller has taken it out of the members. */
    void (*to_lobby)(void *ctx, int slot);
    /* Round-trip time to the client in ms (0 when unknown). */
    uint32_t (*rtt_ms)(void *ctx, int slot);
} sv_session_link;

typedef struct {
    proto_role role;
    int crane; /* operator: crane index, else -1 */
    int capacity;
    int occupied;
    char code[PROTO_CODE_LEN + 1];
} sv_seat;

typedef struct sv_server sv_server;

typedef struct {
    uint32_t id;
    sv_session_link link; /* set by the server that holds the session */
    int active; /* 0 after ICMD_END: no stepping, no joins */
    char path[256];
    world *w;
    const scenario *sc; /* world_scenario(w) */
    char *json;         /* resolved scenario JSON (owned) */
    size_t json_len;
    int n_seats;
    sv_seat seats[SV_MAX_SEATS];
    int n_members;
    int members[SV_MAX_MEMBERS]; /* client slots */
    sv_crane_ctl crane[SIM_MAX_CRANES];
    world_inputs in;
    int paused;
    uint32_t event_seq;
    double step_acc; /* seconds of simulation owed (ticks that are not a multiple of dt) */
    int ring_n, ring_head;
    proto_state ring[SV_RING];
    uint32_t ring_tick[SV_RING]; /* the tick of ring[i] (0: empty), apart: ring_find() scans it */
    /* First tick of the current run of states that are equal except for their tick (0:
     * none). A client that acknowledged a tick of this run has the current state. */
    uint32_t stable_tick;
    uint64_t steps;
    world_state scratch; /* ICMD_RESET keeps the tick going forward through it */
    /* Recording (live sessions, sv_record.c). */
    struct sv_recorder *rec; /* NULL: not recorded */
    /* rec's writer while it records (else NULL) and when it was last flushed, here beside
     * rec and exam, which every step reads: a recorded step touches no line of rec. */
    rec_writer *rec_wr;
    uint64_t rec_flush_ms;
    /* The examiner (live sessions, sv_assess.c); NULL in a replay. */
    assess *exam;
    int exam_sent;           /* deductions sent as events so far */
    int exam_finished;       /* the score was sent */
    int borrowed_world;      /* w belongs to the replay's player */
    int completed;           /* a complete event was sent */
    /* Replay (sv_replay.c): the world is the player's, not the session's own. */
    rec_reader *replay_reader;
    rec_player *player;
    int64_t recording_id; /* the catalog row replayed (0: a file named on the command line) */
    double replay_speed;
    double replay_acc;      /* seconds of recording owed at the current speed */
    double wire_acc;        /* seconds of wire ticks owed */
    uint32_t wire_tick;     /* a replay's tick on the wire: advances in real time while it
                             * plays, never goes back (clients order snapshots by it) */
    uint64_t last_status_ms;
    int status_dirty;
    int replay_event;       /* index of the next recorded event to send */
    /* The anemometer on the jib or boom tip, as snapshots carry it: sampled once a second
     * of simulated time (as a crane's display updates) and at once when the wind is set. */
    double anemo_mps, anemo_dir_rad;
    uint64_t anemo_step; /* the world step it was sampled at (UINT64_MAX: sample now) */
    char file[PROTO_FILE_LEN + 1]; /* opened from the library: its file name, else "" */
    /* The scenario's timeline of conditions (/conditions), played as instructor commands
     * from "scenario" at their simulated times; again from the start after a reset. */
    script cond;
    int cond_next;
    /* The hand signal in force (the last signal event sent, until a reset), for the
     * CATCH_UP of a client that joins later (sv_session_send_catch_up()). */
    int have_signal;
    msg_event last_signal;
} sv_session;

/* Loads the scenario at path (the loader's message in err on failure) and creates the
 * session with seats (codes empty). Returns NULL on failure with err filled. */
sv_session *sv_session_create(uint32_t id, const char *path, char *err, size_t errlen);
/* The same from a resolved scenario JSON (a recording's); path names it in messages. When
 * w is not NULL the session uses that world (owned by someone else: a replay's player)
 * instead of creating one. */
sv_session *sv_session_create_json(uint32_t id, const char *path, const char *json, size_t len,
                                   world *w, char *err, size_t errlen);
void sv_session_destroy(sv_session *s); /* accepts NULL */

/* Seat with this code, or -1. */
int sv_session_find_code(const sv_session *s, const char *code);

/* The session's current tick (the world's step count, what events and snapshots carry). */
uint32_t sv_session_tick_now(const sv_session *s);

/* Membership: the clients that get this session's events and snapshots. add returns 0, or
 * -1 when the session is full (SV_MAX_MEMBERS). remove accepts a slot that is not there. */
int sv_session_add_member(sv_session *s, int slot);
void sv_session_remove_member(sv_session *s, int slot);

/* ------------------------------------------------------------------------------------------
 * Clients and the server (sv_server.c).
 */
typedef enum {
    SV_CL_FREE = 0,
    SV_CL_PENDING, /* connected, no valid hello yet */
    SV_CL_JOINED,
    SV_CL_CLOSING, /* told to go (reject sent), waiting for the disconnect */
} sv_client_state;

typedef struct {
    sv_client_state state;
    uint32_t id;
    char addr[64];
    uint32_t ip; /* IPv4 address in network order, from addr (0: not an address) */
    int quiet;   /* a wrong or unheard code: no reject or disconnect lines in the log */
    char name[PROTO_NAME_LEN + 1];
    proto_role role;
    int crane;        /* operator: crane index, else -1 */
    int session;      /* index of the session watched, or -1 */
    int seat_session; /* index of the session whose seat it holds, or -1 */
    int seat;
    int admin; /* joined with the admin code: in the lobby (session -1) or watching one */
    uint64_t connect_ms;
    /* snapshots */
    uint32_t snap_hz;
    uint32_t snap_acc;
    uint32_t acked_tick;
    uint32_t sent_tick[SV_RING]; /* tick last sent from each ring slot */
    uint64_t last_snap_ms;       /* when the last snapshot went to this client */
    /* counters */
    uint64_t n_msgs, n_bad, n_unauth, n_stale, n_snapshots, n_events;
    uint64_t bad_window_ms;
    uint32_t bad_in_window;
} sv_client;

struct sv_server {
    sv_config cfg;
    sv_catalog *catalog; /* NULL: nothing is recorded or listed */
    char data_dir[256];
    char recordings_dir[300];
    sv_transport tr;
    int n_sessions;
    sv_session *sessions[SV_MAX_SCENARIOS];
    int max_clients;
    sv_client *clients;
    uint32_t next_client_id;
    uint32_t operator_hz, snapshot_hz, tick_hz;
    double tick_s;
    /* The deadman in session ms: SV_DEADMAN_MS, or with --time-scale N > 1 N x 1000 ms (1 s
     * of wall time): a loaded test machine leaves a client unscheduled for 250 ms now and
     * then, which at 12x is 3 s of session time without input. */
    uint64_t deadman_ms;
    uint64_t ticks;
    int shutting_down;
    uint8_t *welcome_buf; /* PROTO_MAX_WELCOME bytes, preallocated */
    size_t max_welcome;   /* the largest welcome any session sends */
    size_t max_packet;    /* ENet's largest packet (sv_net.c sets it): sessions opened later
                           * must have welcomes that fit */
    FILE *out;            /* stdout: the seat lines of sessions opened later (may be NULL) */
    sv_join_limiter *joins; /* wrong codes per address and server */
    /* recordings closed while the server stops, whose debriefs one process writes */
    char (*debrief_queue)[512];
    int n_debrief_queue;
    char admin_code[PROTO_CODE_LEN + 1]; /* opens and ends sessions (--codes admin=) */
    char library[256];    /* the scenario library (--scenarios DIR), "" when there is none */
};

/* Creates the server logic from a config: loads every scenario, assigns codes (--codes for
 * the first session, random for the rest). Returns NULL with err filled ("FILE: /path:
 * what" for scenarios); *exit_code gets SV_EXIT_USAGE for bad input, SV_EXIT_RUNTIME
 * otherwise. The transport may be filled in later (before the first event). */
sv_server *sv_server_create(const sv_config *cfg, const sv_transport *tr, char *err, size_t errlen,
                            int *exit_code);
void sv_server_destroy(sv_server *srv); /* accepts NULL */

/* Writes a "seat SESSION ROLE CRANE CODE" line per seat of every session. */
void sv_server_print_seats(const sv_server *srv, FILE *out);

/* Transport events. slot is in 0..max_clients-1; addr is for logs. */
void sv_server_on_connect(sv_server *srv, int slot, const char *addr, uint64_t now_ms);
void sv_server_on_receive(sv_server *srv, int slot, int channel, const uint8_t *buf, size_t len,
                          uint64_t now_ms);
void sv_server_on_disconnect(sv_server *srv, int slot, uint64_t now_ms);

/* One server tick at now_ms: steps every active session, sends events and snapshots,
 * checks hello timeouts and deadmen. Allocates nothing. */
void sv_server_tick(sv_server *srv, uint64_t now_ms);

/* Tells every client the server is stopping (events, reject) and disconnects them. */
void sv_server_shutdown(sv_server *srv);

/* Sends on the transport; counts nothing. */
int sv_server_send(sv_server *srv, int slot, int channel, const uint8_t *buf, size_t len);
/* Sends MSG_REJECT(reason, text), asks for a disconnect once it went out, and takes the
 * client out of its session (announce: role_left/operator_lost events and a roster to the
 * rest). The slot stays SV_CL_CLOSING until the transport reports the disconnect. */
void sv_server_reject(sv_server *srv, int slot, int reason, const char *text, int announce);

/* Session work that needs the clients (sv_session.c). */
/* Sends an event (reliable, stamped with the session's tick and the next event seq) to
 * every member, and logs it. */
void sv_session_emit(sv_server *srv, sv_session *s, int type, const char *a, const char *b,
                     vec3 point, double value);
/* The same stamped with `tick` (an event for a step that has passed: a deduction). */
void sv_session_emit_at(sv_server *srv, sv_session *s, uint32_t tick, int type, const char *a,
                        const char *b, vec3 point, double value);
/* Sends one PEV_SWITCHED (a = crane id, b = "name=state", value = the new bits) to every
 * member of s for each of crane's switches that changed since before. */
void sv_input_announce(sv_server *srv, sv_session *s, int crane, uint32_t before);
/* As sv_session_emit, but a signal (PEV_SIGNAL) does not reach the operators of cranes with
 * FAULT_SIGNAL_DROP (it is still logged and recorded: the others saw it). */
void sv_session_emit_signal(sv_server *srv, sv_session *s, const char *a, const char *b,
                            double value);
/* Ends the session (ICMD_END, ICMD_END_SESSION): session_ended from `who`, its recording
 * finished, every member rejected with REJECT_SESSION_ENDED. */
void sv_session_end(sv_server *srv, sv_session *s, const char *who);
/* Fills the MSG_SESSION_INFO of a session; codes only when with_codes. */
void sv_session_info(const sv_server *srv, const sv_session *s, int with_codes,
                     msg_session_info *out);
/* Sends the roster to every member. */
void sv_session_send_roster(sv_server *srv, sv_session *s);
/* Fills the MSG_CATCH_UP of a session as it is now: the signal in force (answered when the
 * examiner says so) and the targets done (docs/protocol.md 4.18). */
void sv_session_catch_up(const sv_session *s, msg_catch_up *out);
/* Sends it to the client at slot (right after its welcome). */
void sv_session_send_catch_up(const sv_session *s, int slot);
/* One server tick of one session: steps the world (unless paused or ended), events,
 * deadman, snapshots to the members that are due one. */
void sv_session_tick(sv_server *srv, sv_session *s, uint64_t now_ms);
/* Applies an instructor command other than ICMD_JOIN; returns 0, or SV_EINVAL when the
 * command or its arguments are invalid (nothing changed). */
int sv_session_instructor(sv_server *srv, sv_session *s, sv_client *cl, const msg_instructor *m);
/* Forgets every baseline (the tick went back or a state changed in place): members get a
 * full snapshot next. */
void sv_session_invalidate_ring(sv_server *srv, sv_session *s);
/* The code of one-place seat `seat` was presented by the client at slot: the client that
 * holds it gets REJECT_TAKEN_OVER and is dropped, and the seat is free. Returns 0, or -1
 * when the seat has more places or nobody holds it. */
int sv_session_take_over(sv_server *srv, sv_session *s, int seat, int slot);
/* A client acknowledged `tick`: kept when the server sent it that tick. */
void sv_session_ack(sv_session *s, sv_client *cl, uint32_t tick);

/* ENet's allocator (sv_pool.c). sv_pool_enet_initialize() is enet_initialize() with ENet's
 * small blocks taken from free lists (single-threaded: the process's ENet calls must all
 * come from one thread); returns enet_initialize's result. sv_pool_release() frees the
 * blocks kept, after enet_deinitialize(). */
int sv_pool_enet_initialize(void);
void sv_pool_release(void);
/* The allocator itself: blocks of at least `size` bytes, 16-byte aligned, NULL when out of
 * memory; sv_pool_free takes NULL or a block of sv_pool_malloc. */
void *sv_pool_malloc(size_t size);
void sv_pool_free(void *p);
/* Bytes held on the free lists (at most 8 MiB per size class). */
size_t sv_pool_kept_bytes(void);

/* Adds a session (ids go on from the largest), gives its seats random codes and prints its
 * seat lines on stdout. Returns its index, or -1 (err filled) when the server is full. */
int sv_server_add_session(sv_server *srv, sv_session *s, char *err, size_t errlen);
/* Takes a joined admin out of any session into the lobby (a welcome to session 0). */
void sv_server_to_lobby(sv_server *srv, int slot);
/* The session's index by id, or -1. */
int sv_server_find_session(const sv_server *srv, uint32_t id);

/* ------------------------------------------------------------------------------------------
 * Recording of live sessions (sv_record.c): every input that changed, world operation,
 * event, hash and keyframe of a session goes to its rec_writer; the catalog row follows.
 * A write error stops the recording (recording_stopped to every client, once) and the
 * session goes on. parent_id/parent_file/parent_step: a branch's origin (0/NULL/0).
 */
void sv_record_start(sv_server *srv, sv_session *s, int64_t parent_id, const char *parent_file,
                     uint64_t parent_step);
void sv_record_inputs(sv_session *s);     /* before each world_step() */
void sv_record_after_step(sv_session *s); /* after each world_step() */
void sv_record_op(sv_session *s, const rec_op *op);
void sv_record_event(sv_session *s, const msg_event *ev);
/* Once a tick: flushes once a second; tells the clients when the recording stopped. */
void sv_record_tick(sv_server *srv, sv_session *s, uint64_t now_ms);
/* Closes the recording and finishes its catalog row (session end, server stop). */
void sv_record_finish(sv_server *srv, sv_session *s);
/* Tells one client that this session is not being recorded, when that is so (joins). */
void sv_record_tell(sv_server *srv, sv_session *s, int slot);
/* Rows of processes that are gone, still marked running: finished from their files as
 * SV_REC_INCOMPLETE (duration up to the last intact chunk, counts from its events). With
 * debriefs, their recordings' debriefs (the intact part) are written by one detached
 * process (sv_debrief_spawn), so neither a starting server nor a listing waits for them. */
void sv_record_reconcile(sv_catalog *c, int debriefs);
/* The data directory, its recordings folder and the catalog (sv_server_create). A directory
 * that cannot be used leaves srv->catalog NULL and returns SV_EIO: sessions then run
 * unrecorded and say so. */
int sv_record_open_catalog(sv_server *srv);
/* The build id written into recordings and compared on replay. */
const char *sv_record_build_id(void);

/* ------------------------------------------------------------------------------------------
 * The live assessment (sv_assess.c): the session's examiner is fed each step's world and
 * the hand signals relayed; its deductions go to every member as PEV_DEDUCTION events (and
 * so into the recording) and the score as PEV_SCORE when the session ends.
 */
/* Creates s->exam from the rules in the session's scenario JSON. Returns 0, or SIM_E* with
 * "PATH: /assessment/...: what" in err (the session must then not start). */
int sv_assess_start(sv_session *s, char *err, size_t errlen);
/* The signal number of a PEV_SIGNAL event's b ("NAME" or "NAME MOVE_SLOWLY"), or -1. */
int sv_assess_signal_number(const char *b);
/* A PEV_SIGNAL event the session sent (b = "NAME[ MOVE_SLOWLY]"). */
void sv_assess_event(sv_session *s, const msg_event *ev);
/* After each world_step(): feeds the examiner and sends its new deductions. */
void sv_assess_after_step(sv_server *srv, sv_session *s);
/* The session ends: the last deductions and the score, once. */
void sv_assess_finish(sv_server *srv, sv_session *s);

/* ------------------------------------------------------------------------------------------
 * Debriefs (sv_debrief.c): one self-contained HTML file per recording (docs/debrief.md).
 */
/* The debrief's path for a recording: the recording's with ".html" in place of ".crec"
 * (appended when it has no such ending). */
void sv_debrief_path(char *out, size_t cap, const char *recording);
/* The assessment a debrief found: the score and the deductions (malloc'd, d[0..n); free
 * it). */
typedef struct {
    double score;
    int passed;
    int n;
    sv_rec_deduction *d;
} sv_debrief_result;

/* Re-simulates the recording, scores it and writes its debrief to out_path (through a
 * temporary file renamed into place, so a reader never sees half of it); res (may be NULL)
 * receives the assessment. Returns 0, or a negative code with "FILE: what" in err. */
int sv_debrief_write(const char *recording, const char *out_path, sv_debrief_result *res, char *err,
                     size_t errlen);
/* Writes the debriefs of recordings that just closed (files[0..n)), one after the other,
 * in one detached process at a low priority, so the loop does not wait for the
 * re-simulation and a stopping server with many sessions does not start one process per
 * recording. Logs where each went, or why not, on stderr. */
void sv_debrief_spawn(char (*files)[512], int n);

/* ------------------------------------------------------------------------------------------
 * Replay sessions (sv_replay.c).
 */
/* Opens the recording at file and creates a replay session (paused at its first step).
 * Returns NULL with err filled ("FILE: offset N, chunk K: ..." for a damaged header). */
sv_session *sv_replay_create(uint32_t id, const char *file, int64_t recording_id, char *err,
                             size_t errlen);
/* One server tick of a replay: plays at its speed, sends the recorded events, reports
 * divergences, and its status twice a second. */
void sv_replay_tick(sv_server *srv, sv_session *s, uint64_t now_ms);
/* The replay commands (ICMD_SEEK ... ICMD_BRANCH); SV_EINVAL when not one of them or its
 * argument is out of range. */
int sv_replay_instructor(sv_server *srv, sv_session *s, sv_client *cl, const msg_instructor *m);
/* Sends the replay's status (slot -1: every member) and, to one slot, its timeline marks
 * followed by its recorded deductions with their words (MSG_REPLAY_DEDUCTIONS). */
void sv_replay_send_status(sv_server *srv, sv_session *s, int slot);
void sv_replay_send_marks(sv_server *srv, sv_session *s, int slot);
/* ICMD_OPEN_RECORDING: a replay of catalog row id as a new session; its index or -1. */
int sv_replay_open_catalog(sv_server *srv, int64_t id, char *err, size_t errlen);
/* ICMD_LIST_RECORDINGS: the newest rows of the catalog to one client. */
void sv_replay_send_list(sv_server *srv, int slot);

/* Before a code from this client is looked at: 0 to look at it, or 1 when the failed-join
 * limiter refuses it unheard (REJECT_RATE_LIMITED has been sent, with the wait). */
int sv_server_join_refused(sv_server *srv, int slot, uint64_t now_ms);
/* The code this client presented was wrong (a join code or any other code checked the same
 * way): charged to its address and the server, REJECT_BAD_CODE sent with `text`, no log
 * line (sv_limiter_join_report() sums them up). */
void sv_server_wrong_code(sv_server *srv, int slot, const char *text, uint64_t now_ms);
/* ------------------------------------------------------------------------------------------
 * The scenario library (sv_library.c).
 */
/* Chooses the library folder: --scenarios DIR, else ./scenarios, else the project's. */
void sv_library_init(sv_server *srv);
/* The library's scenario files that load, by file name (at most
 * PROTO_MAX_SCENARIOS_LISTED). Returns 0 (an empty list without a library), or SV_EIO. */
int sv_library_list(const sv_server *srv, msg_scenario_list *out);
/* Opens a new live session of library file `file` (a bare name) for `who`: random codes,
 * its seat lines on stdout, recorded, session_opened as its first event. Returns its
 * index, or -1 with err filled. */
int sv_library_open(sv_server *srv, const char *file, const char *who, char *err, size_t errlen);

/* Number of clients not yet free (connected or closing). */
int sv_server_client_count(const sv_server *srv);

#endif
