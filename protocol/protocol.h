/*
 * protocol.h: the public interface of protocol/, the wire format between crane-server and
 * its clients, and nothing else: message types, bit packing, quantisation, snapshot delta
 * encoding and version negotiation. No sockets, no clocks; ENet carries the bytes.
 * docs/protocol.md describes every message byte by byte.
 *
 * Rules that hold for every function here:
 *  - Encoders write into a caller's buffer and return the number of bytes written, or a
 *    negative PROTO_E* code (PROTO_ENOSPACE when the buffer is too small). They never
 *    allocate.
 *  - Decoders take untrusted bytes and a length, never read outside them, and return 0 or a
 *    negative PROTO_E* code; on error the output is unspecified but safe to discard.
 *  - Strings on the wire are length-prefixed UTF-8 without terminator; decoded strings are
 *    always NUL-terminated and truncated to their buffer.
 *  - All multi-byte integers are little-endian. Bit-packed sections fill each byte from its
 *    least significant bit.
 */
#ifndef CRANE_PROTOCOL_H
#define CRANE_PROTOCOL_H

#include "sim.h"

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define PROTO_VERSION 8
#define PROTO_DEFAULT_PORT 7771
#define PROTO_MAGIC 0x43 /* 'C': first byte of every message */

/* ENet channels. */
enum {
    PROTO_CH_CONTROL = 0, /* reliable, ordered: hello, welcome, reject, events, signals,
                             instructor commands, session lists, roster */
    PROTO_CH_STATE = 1,   /* unreliable, sequenced: snapshots, inputs, acks */
    PROTO_CH_COUNT = 2,
};

/* No snapshot may exceed this (ENet turns a fragmented unreliable packet into a reliable
 * one; 1,200 bytes stay under every common path MTU with IP/UDP/ENet headers). */
#define PROTO_MAX_SNAPSHOT 1200
/* The largest message of any kind the server accepts from a client. */
#define PROTO_MAX_CLIENT_MSG 512
/* The largest welcome (it carries the resolved scenario JSON). */
#define PROTO_MAX_WELCOME (256 * 1024)

#define PROTO_ERRORS(X)                                                                            \
    X(PROTO_OK, 0, "success")                                                                      \
    X(PROTO_ENOSPACE, -1, "buffer too small")                                                      \
    X(PROTO_ETRUNC, -2, "message truncated")                                                       \
    X(PROTO_EMAGIC, -3, "not a crane protocol message")                                            \
    X(PROTO_ETYPE, -4, "unknown or unexpected message type")                                       \
    X(PROTO_ERANGE, -5, "field out of range")                                                      \
    X(PROTO_EBASELINE, -6, "snapshot baseline missing")                                            \
    X(PROTO_ETRAILING, -7, "trailing bytes after message")                                         \
    X(PROTO_EINVAL, -8, "invalid argument")

enum {
#define PROTO_ERR_ENUM(name, val, text) name = val,
    PROTO_ERRORS(PROTO_ERR_ENUM)
#undef PROTO_ERR_ENUM
};

/* Static text for a PROTO_E* code (never NULL). */
const char *proto_strerror(int err);

/* ------------------------------------------------------------------------------------------
 * Message types: the second byte of every message, after PROTO_MAGIC.
 */
typedef enum {
    MSG_HELLO = 1,              /* client -> server, control */
    MSG_WELCOME = 2,            /* server -> client, control */
    MSG_REJECT = 3,             /* server -> client, control, then disconnect */
    MSG_INPUT = 4,              /* operator -> server, state */
    MSG_ACK = 5,                /* any client -> server, state: last snapshot received */
    MSG_SNAPSHOT = 6,           /* server -> client, state */
    MSG_EVENT = 7,              /* server -> client, control */
    MSG_SIGNAL = 8,             /* signal person -> server, control; relayed as an event */
    MSG_INSTRUCTOR = 9,         /* instructor -> server, control */
    MSG_LIST_REQUEST = 10,      /* instructor -> server, control */
    MSG_SESSION_LIST = 11,      /* server -> instructor, control */
    MSG_ROSTER = 12,            /* server -> client, control: who is in the session */
    MSG_REPLAY_STATUS = 13,     /* server -> members of a replay session, control */
    MSG_REPLAY_MARKS = 14,      /* server -> members of a replay session, control, once */
    MSG_RECORDING_LIST = 15,    /* server -> instructor, control: the catalog */
    MSG_SCENARIO_LIST = 16,     /* server -> admin, control: the scenario library */
    MSG_SESSION_INFO = 17,      /* server -> instructor, control: one session's seats and state */
    MSG_CATCH_UP = 18,          /* server -> client, control: right after each WELCOME into a
                                 * session, the signal in force and the task's state */
    MSG_REPLAY_DEDUCTIONS = 19, /* server -> a client joining a replay session, control, once:
                                 * the recorded deductions with their words */
} proto_msg_type;

/* Returns the message type of a datagram (> 0), or a negative PROTO_E* code. */
int proto_peek_type(const uint8_t *buf, size_t len);

/* ------------------------------------------------------------------------------------------
 * Bit packing with a sticky error (ioquake3's msg_t idea): once a read or write overflows,
 * every later call is a no-op and the error stays set; callers check once at the end.
 */
typedef struct {
    uint8_t *buf;
    size_t cap; /* bytes */
    size_t bit; /* next bit to write */
    int error;  /* PROTO_ENOSPACE once overflowed */
} proto_writer;

typedef struct {
    const uint8_t *buf;
    size_t len; /* bytes */
    size_t bit; /* next bit to read */
    int error;  /* PROTO_ETRUNC once past the end, or PROTO_ERANGE */
} proto_reader;

void proto_writer_init(proto_writer *w, uint8_t *buf, size_t cap);
void proto_reader_init(proto_reader *r, const uint8_t *buf, size_t len);
void proto_write_bits(proto_writer *w, uint32_t value, int nbits); /* 1..32 bits */
uint32_t proto_read_bits(proto_reader *r, int nbits);
void proto_write_varint(proto_writer *w, uint64_t v); /* LEB128 */
uint64_t proto_read_varint(proto_reader *r);          /* at most 10 bytes */
void proto_write_svarint(proto_writer *w, int64_t v); /* zigzag + LEB128 */
int64_t proto_read_svarint(proto_reader *r);
void proto_write_string(proto_writer *w, const char *s, size_t max); /* varint length */
void proto_read_string(proto_reader *r, char *out, size_t outlen, size_t max);
/* Bytes used so far (rounded up). */
size_t proto_writer_bytes(const proto_writer *w);
/* 0 when every byte was consumed (trailing padding bits in the last byte allowed). */
int proto_reader_finish(proto_reader *r);

/* ------------------------------------------------------------------------------------------
 * Handshake
 */
typedef enum {
    ROLE_NONE = 0,
    ROLE_OPERATOR = 1,
    ROLE_SIGNAL = 2,
    ROLE_INSTRUCTOR = 3,
    ROLE_OBSERVER = 4,
} proto_role;
const char *proto_role_name(proto_role r); /* "operator", "signal", "instructor", ... */

#define PROTO_CODE_LEN 16
#define PROTO_NAME_LEN 32

typedef struct {
    uint16_t version;
    char code[PROTO_CODE_LEN + 1]; /* join code; decides session and role */
    char name[PROTO_NAME_LEN + 1]; /* display name */
} msg_hello;

typedef struct {
    uint32_t client_id;
    uint8_t role; /* proto_role */
    int8_t crane; /* operator: index of the crane in the scenario, else -1 */
    uint32_t session_id;
    uint16_t tick_hz;     /* server simulation tick rate */
    uint16_t snapshot_hz; /* snapshots to this client per second */
    double dt;            /* physics step of the scenario (s) */
    uint32_t tick;        /* the session's current tick */
    const char *scenario; /* resolved scenario JSON; on decode points into the buffer */
    uint32_t scenario_len;
} msg_welcome;

typedef enum {
    REJECT_BAD_CODE = 1,
    REJECT_SEAT_TAKEN = 2,
    REJECT_VERSION = 3,
    REJECT_SERVER_FULL = 4,
    REJECT_MALFORMED = 5,
    REJECT_KICKED = 6,   /* too much garbage from this peer */
    REJECT_SHUTDOWN = 7, /* the server is stopping */
    REJECT_SESSION_ENDED = 8,
    REJECT_RATE_LIMITED = 11, /* too many wrong codes: the text says how long to wait */
    REJECT_TAKEN_OVER = 12,   /* the same code joined again from a new connection */
} proto_reject_reason;

/* The admin's welcome: session_id 0 and an empty scenario (the lobby). An admin watches no
 * session until ICMD_JOIN; it opens (ICMD_OPEN_SESSION) and ends (ICMD_END_SESSION) them. */
#define PROTO_LOBBY_SESSION 0

typedef struct {
    uint8_t reason;
    char text[128];
} msg_reject;

/* ------------------------------------------------------------------------------------------
 * Operator input: the current frame plus up to PROTO_INPUT_REDUNDANCY - 1 earlier ones, so
 * one lost packet loses nothing. Levers are quantised to 1/32767.
 *
 * A ticked input (ticked = 1, bit 7 of the n_frames byte on the wire) carries in every frame
 * the world tick it is meant for: the server applies the frame at that tick, however early
 * it came, and releases the levers when it reaches a tick that no frame was sent for
 * (docs/protocol.md 4.4). An input without ticks is applied when it arrives.
 */
#define PROTO_INPUT_REDUNDANCY 4
#define PROTO_INPUT_TICKED 0x80u /* the n_frames byte's flag: the frames carry ticks */

typedef struct {
    uint32_t seq;
    uint32_t tick;               /* ticked inputs: the world tick it is meant for; else 0 */
    int16_t lever[SIM_MAX_AXES]; /* lever * 32767 */
    uint32_t switches;           /* SIM_SW_* */
} proto_input_frame;

typedef struct {
    uint32_t ack_tick; /* last snapshot tick received */
    uint8_t n_axes;
    uint8_t n_frames; /* 1..PROTO_INPUT_REDUNDANCY, newest first */
    uint8_t ticked;   /* 1: every frame's tick is sent (ticks do not rise from newest to oldest) */
    proto_input_frame frames[PROTO_INPUT_REDUNDANCY];
} msg_input;

typedef struct {
    uint32_t ack_tick;
} msg_ack;

/* ------------------------------------------------------------------------------------------
 * Quantised world state, the content of a snapshot. Precision:
 *   positions 1 mm, linear velocities 1 mm/s, revolute axes 1e-4 rad (0.0057 deg, better
 *   than 0.01 deg), prismatic axes and rope lengths 1 mm, axis rates 1e-4 rad/s or
 *   1 mm/s, orientations smallest-three (3 x 16 bits of the components in [-1/sqrt2,
 *   1/sqrt2]), angular velocities 1 mrad/s, rope tensions 100 N (10 kg of load), capacity 0.1 %.
 */
typedef struct {
    int32_t q[SIM_MAX_AXES];
    int32_t qd[SIM_MAX_AXES];
    uint16_t capacity_dpct; /* capacity % x 10 */
    uint8_t flags;          /* PROTO_CF_* */
} proto_crane;

#define PROTO_CF_WARNING 0x1u
#define PROTO_CF_CUTOUT 0x2u
#define PROTO_CF_HALT 0x4u
#define PROTO_CF_NO_OPERATOR 0x8u

typedef struct {
    int32_t x[3];  /* mm */
    int32_t v[3];  /* mm/s */
    uint8_t q_big; /* index of the largest quaternion component (w, x, y, z) */
    int16_t q3[3]; /* the other three, x 32767 * sqrt2 */
    int32_t w[3];  /* mrad/s */
} proto_body;

typedef struct {
    int32_t tension; /* units of 100 N */
    int32_t length0; /* mm */
} proto_rope;

typedef struct {
    uint32_t tick;
    uint16_t step_hz; /* physics steps (ticks) per second, round(1 / dt); 0: unknown.
                       * Sent in full snapshots, inherited by deltas; the deltas of
                       * positions are against a prediction that uses it. */
    uint8_t n_cranes, n_bodies, n_ropes;
    uint8_t n_axes[SIM_MAX_CRANES];
    uint8_t paused;
    int16_t wind_dmps;     /* wind speed x 10 */
    int16_t wind_dir_cdeg; /* wind direction, centi-degrees */
    proto_crane crane[SIM_MAX_CRANES];
    proto_body body[SIM_MAX_BODIES];
    proto_rope rope[SIM_MAX_ROPES];
} proto_state;

/* Quantises a world state. The scenario gives the axis kinds (revolute or prismatic). */
void proto_state_from_world(proto_state *out, const scenario *s, const world_state *st,
                            const uint32_t *crane_flags_extra);
/* Quantises a wind (speed m/s, direction rad) into out's wind fields: what the server does
 * with the anemometer's reading (docs/server.md). */
void proto_state_set_wind(proto_state *out, double speed_mps, double direction_rad);

/* A dequantised view for clients: what a viewer interpolates and draws. */
typedef struct {
    uint32_t tick;
    int n_cranes, n_bodies, n_ropes;
    double q[SIM_MAX_CRANES][SIM_MAX_AXES], qd[SIM_MAX_CRANES][SIM_MAX_AXES];
    double capacity_pct[SIM_MAX_CRANES];
    uint8_t crane_flags[SIM_MAX_CRANES];
    vec3 x[SIM_MAX_BODIES], v[SIM_MAX_BODIES], w[SIM_MAX_BODIES];
    quat q_body[SIM_MAX_BODIES];
    double tension_n[SIM_MAX_ROPES], length0_m[SIM_MAX_ROPES];
    int paused;
    double wind_mps, wind_dir_rad;
} proto_view;

void proto_state_to_view(const proto_state *st, const scenario *s, proto_view *out);

/* ------------------------------------------------------------------------------------------
 * Snapshots: delta-encoded against a baseline the client acknowledged (baseline_tick != 0),
 * or full (baseline_tick == 0). The encoder never writes more than PROTO_MAX_SNAPSHOT.
 */
typedef struct {
    uint8_t seq; /* the server's count of snapshots to this client, mod 256 */
    uint32_t tick;
    uint32_t baseline_tick; /* 0: full snapshot */
    proto_state state;      /* decoded result (complete, baseline applied) */
} msg_snapshot;

/* The sequence byte is at a fixed offset so that a server stamps each client's count into
 * an encoded snapshot (the encoder writes 0). A client tells lost snapshots from the gaps:
 * the server thins snapshots while nothing moves, so their rate cannot tell it. */
#define PROTO_SNAPSHOT_SEQ_OFFSET 2
/* Writes seq into an encoded snapshot of len bytes (nothing if it is too short). */
void proto_snapshot_stamp(uint8_t *buf, size_t len, uint8_t seq);
/* Reads the sequence byte and the baseline tick (0 = full) of a snapshot without decoding
 * it; either pointer may be NULL. proto_snapshot_baseline() is this for the tick alone. */
int proto_snapshot_peek(const uint8_t *buf, size_t len, uint8_t *seq, uint32_t *baseline_tick);

/* Encodes `cur` against `base` (NULL, or baseline_tick 0, for a full snapshot). Returns
 * the size, or PROTO_ENOSPACE if it would exceed min(cap, PROTO_MAX_SNAPSHOT). */
int proto_encode_snapshot(uint8_t *buf, size_t cap, const proto_state *cur,
                          const proto_state *base);

/* Reads the baseline tick of a snapshot without decoding it (0 = full). */
int proto_snapshot_baseline(const uint8_t *buf, size_t len, uint32_t *baseline_tick);

/* Decodes a snapshot; `base` must be the state of its baseline tick when it has one
 * (PROTO_EBASELINE otherwise). */
int proto_decode_snapshot(const uint8_t *buf, size_t len, const proto_state *base,
                          msg_snapshot *out);

/* ------------------------------------------------------------------------------------------
 * Events (reliable, tick-stamped). The simulation's events keep their sim.h codes; the
 * server adds its own after them.
 */
typedef enum {
    PEV_SIM_BASE = 0,     /* + event_type from sim.h */
    PEV_SIGNAL = 32,      /* a hand signal: a = who, b = signal name */
    PEV_ROLE_JOINED = 33, /* a = name, b = role[/crane] */
    PEV_ROLE_LEFT = 34,
    PEV_OPERATOR_LOST = 35, /* a = crane: its operator disconnected, crane brakes */
    PEV_PAUSED = 36,        /* instructor actions: a = instructor name */
    PEV_RESUMED = 37,
    PEV_RESET = 38,
    PEV_WIND_SET = 39, /* value = speed (m/s), point.x = direction (rad) */
    PEV_FAULT = 40,    /* b = fault name */
    PEV_SESSION_ENDED = 41,
    PEV_DEADMAN = 42,           /* a = crane: no input for 250 ms (ticked: none for the
                                 * tick, 250 ms past the last one's), levers to neutral */
    PEV_RECORDING_STOPPED = 43, /* b = why (the session goes on unrecorded) */
    PEV_REPLAY_DIVERGED = 44,   /* replay: the re-simulated state's hash differs from the
                                 * recorded one at step value; a = "step N" */
    PEV_BRANCH_OPENED = 45,     /* to the instructor who asked: a = "session N", b = the
                                 * operator seat's code */
    PEV_REPLAY_END = 46,        /* replay: the last recorded step was reached (paused) */
    PEV_SWITCHED = 47,          /* an operator turned a switch: a = crane, b = "name=state"
                                 * ("lmi_bypass=on", "heave=crane"), value = all its bits */
    PEV_SESSION_OPENED = 48,    /* the first event of a session an admin opened: a = the
                                 * admin's name, b = the library file, value = session id */
    PEV_GUST = 49,              /* an instructor set a gust profile: a = instructor name,
                                 * b = "turbulence" or "gust"; value = sigma or peak (m/s);
                                 * point = (length scale m, seed) or (rise s, duration s) */
    /* The examiner (assess/, docs/debrief.md). 54 is spare. */
    PEV_DEDUCTION = 52, /* tick = the step it is for; a = rule kind ("collision"), b = what,
                         * point = where, value = points deducted */
    PEV_SCORE = 53,     /* at the session's end: a = "pass" or "fail", b = "N deductions",
                         * value = the score */
    PEV_HORN = 56,              /* an operator's horn (SIM_SW_HORN): a = crane, b = "on" when it
                                 * starts sounding, "off" when it stops; value = all its bits */
    PEV_SEAT_TAKEN_OVER = 55,   /* a = name of the new holder, b = role[/crane]: the seat's
                                 * code joined from a new connection, the old one was dropped */
} proto_event_type;

/* Wire/JSON name of an event type ("collision", "role_joined", ...), or "unknown". */
const char *proto_event_name(int type);

typedef struct {
    uint32_t tick;
    uint8_t type; /* proto_event_type (sim events: their event_type value) */
    char a[2 * SIM_ID_LEN + 2];
    char b[2 * SIM_ID_LEN + 2];
    vec3 point;   /* 1 mm on the wire */
    double value; /* float32 on the wire */
    uint32_t seq; /* per-session event sequence number, from 1 */
} msg_event;

/* ------------------------------------------------------------------------------------------
 * Hand signals and instructor commands.
 */
typedef struct {
    uint8_t signal;      /* sim_signal (OSHA 1926 Subpart CC Appendix A), see sim.h */
    uint8_t move_slowly; /* the MOVE SLOWLY modifier */
    /* 0: to every crane (the 4-byte message); 1: to the crane of index `crane` only (one
     * more byte), as a lift director signals one crane of a tandem lift. */
    uint8_t addressed;
    uint8_t crane; /* 0..SIM_MAX_CRANES-1 when addressed; the server checks its count */
} msg_signal;

/* A scenario file name in the server's library (no directory). */
#define PROTO_FILE_LEN 63

typedef enum {
    ICMD_PAUSE = 1,
    ICMD_RESUME = 2,
    ICMD_RESET = 3,
    ICMD_SET_WIND = 4, /* speed, direction, gust amplitude, gust period */
    ICMD_FAULT = 5,    /* fault code below */
    ICMD_END = 6,
    ICMD_JOIN = 7, /* observe session `session_id` (instructor joins any session) */
    /* Replay sessions only (ICMD_PAUSE and ICMD_RESUME also pause and play them): */
    ICMD_SEEK = 8,        /* go to recorded step `arg` */
    ICMD_SPEED = 9,       /* playback speed `speed`, 0.25..16 */
    ICMD_STEP = 10,       /* one physics step forward (paused) */
    ICMD_NEXT_EVENT = 11, /* seek to the next recorded event of type `event_type` (255: any) */
    ICMD_PREV_EVENT = 12, /* ... the previous one */
    ICMD_BRANCH = 13,     /* a new live session from this replay's current state */
    /* Any session: */
    ICMD_OPEN_RECORDING = 14, /* host a replay of catalog row `arg` and watch it */
    ICMD_LIST_RECORDINGS = 15, /* answered with MSG_RECORDING_LIST */
    /* The admin only (joined with the admin code): */
    ICMD_OPEN_SESSION = 16,    /* open a session of library file `scenario`; answered with
                                * MSG_SESSION_INFO (with its join codes) */
    ICMD_LIST_SCENARIOS = 17,  /* answered with MSG_SCENARIO_LIST */
    /* Any instructor, live sessions: */
    ICMD_SET_GUST = 18,        /* gust profile `gust_kind` with `gust`, seed `arg` */
    ICMD_END_SESSION = 20,     /* the admin only: end session `session_id` (as ICMD_END) */
} proto_icmd;

typedef enum {
    PROTO_GUST_TURBULENCE = 0, /* gust[0] sigma m/s (0..30; 0 off), gust[1] length scale m
                                * (0: the default, 340.2; else 1..10000), arg = seed */
    PROTO_GUST_DISCRETE = 1,   /* from now: gust[0] peak m/s (-100..100; 0 off), gust[1]
                                * rise s (0..3600), gust[2] duration s (0..3600) */
} proto_gust_kind;

typedef enum {
    FAULT_HOIST_BRAKE = 1, /* hoist brake slips: the hoist creeps down */
    FAULT_SLEW_JAM = 2,    /* slew drive stops responding */
    FAULT_LMI_FAIL = 3,    /* load moment limiter out of service (bypassed) */
    FAULT_CLEAR = 4,       /* clear all faults */
    FAULT_LMI_DRIFT = 5,   /* the LMI's load sensor reads `value` % wrong (-90..900) */
    FAULT_SIGNAL_DROP = 6, /* hand signals stop reaching the crane's operator (the signal
                            * person is not told) */
    FAULT_SLEW_BRAKE = 7,  /* the slew brake fails to hold: the slew creeps on when the
                            * lever is released */
} proto_fault;
/* ICMD_FAULT's fault byte: the code in bits 0-6, this bit when the fault is announced. The
 * fault event's point.x is 1 for an announced fault and 0 for a hidden one. */
#define PROTO_FAULT_ANNOUNCED 0x80u

typedef struct {
    uint8_t cmd; /* proto_icmd */
    uint32_t session_id;
    float wind[4]; /* ICMD_SET_WIND: speed m/s, direction rad, gust amp m/s, gust period s */
    uint8_t fault; /* ICMD_FAULT: proto_fault */
    uint8_t announced; /* ICMD_FAULT: 1 tells the whole crew (the fault byte's bit 7 on the
                        * wire, PROTO_FAULT_ANNOUNCED); 0, the default, hides it from all but
                        * the instructors (a detection exercise) */
    int8_t crane;  /* ICMD_FAULT: crane index */
    uint64_t arg;  /* ICMD_SEEK: step; ICMD_OPEN_RECORDING: catalog id */
    float speed;   /* ICMD_SPEED */
    uint8_t event_type; /* ICMD_NEXT_EVENT, ICMD_PREV_EVENT: proto_event_type, 255 any */
    float value;        /* ICMD_FAULT FAULT_LMI_DRIFT: the sensor's error (%) */
    uint8_t gust_kind;  /* ICMD_SET_GUST: proto_gust_kind */
    float gust[3];      /* ICMD_SET_GUST: see proto_gust_kind; arg = turbulence seed */
    char scenario[PROTO_FILE_LEN + 1]; /* ICMD_OPEN_SESSION: a library file name */
} msg_instructor;

/* The instructor command of an instructor's script line (wind, turbulence, gust, fault,
 * pause, resume, reset, open, end_session; docs/script-format.md) for session_id; the
 * other lines give 0 (not an instructor's), else 1 with *out filled. end_session without
 * an id gives session_id `last_opened`. */
int proto_instructor_from_script(const script_cmd *c, uint32_t session_id, uint32_t last_opened,
                                 msg_instructor *out);

#define PROTO_MAX_STEP ((uint64_t)1 << 53) /* recorded steps and catalog ids on the wire */
#define PROTO_SPEED_MIN 0.25f
#define PROTO_SPEED_MAX 16.0f
#define PROTO_ANY_EVENT 255

/* Where a replay session is (sent on every change and twice a second). */
typedef struct {
    uint64_t step, first_step, last_step; /* recorded physics steps */
    double dt;                            /* the recording's physics step (s) */
    float speed;
    uint8_t playing;     /* 0 paused, 1 playing */
    uint32_t divergences; /* stored hashes the re-simulation did not match */
    uint32_t recording_id; /* catalog id, 0 when opened from a file */
} msg_replay_status;

/* The recorded events a timeline marks (collisions, warnings, cut-outs, signals, deductions,
 * completion, faults), in step order; at most PROTO_MAX_MARKS (the first ones). */
#define PROTO_MAX_MARKS 512
typedef struct {
    uint16_t n;
    struct {
        uint64_t step;
        uint8_t type; /* proto_event_type */
    } m[PROTO_MAX_MARKS];
} msg_replay_marks;

/* The recording's deductions (its `deduction` events as they were sent live: the step, the
 * points, the rule and what happened), in step order; at most PROTO_MAX_DEDUCTIONS (the
 * first ones). A replay's client lists each one's words before the replay reaches it. */
#define PROTO_MAX_DEDUCTIONS 256
#define PROTO_DEDUCTION_STR_MAX (2 * SIM_ID_LEN + 1) /* rule and text, as an event's a and b */
typedef struct {
    uint16_t n;
    struct {
        uint64_t step; /* recorded step, <= PROTO_MAX_STEP, not below the previous one's */
        float points;  /* finite, >= 0 */
        char rule[PROTO_DEDUCTION_STR_MAX + 1]; /* "collision", "stop_response", ... */
        char text[PROTO_DEDUCTION_STR_MAX + 1]; /* "lamp_post/bundle 0.62 m/s", ... */
    } d[PROTO_MAX_DEDUCTIONS];
} msg_replay_deductions;

#define PROTO_MAX_RECORDINGS_LISTED 32
typedef struct {
    uint8_t n;
    struct {
        uint32_t id;
        char scenario[SIM_NAME_LEN];
        uint64_t start_unix_s;
        float duration_s;
        uint8_t result; /* 0 running, 1 completed, 2 not completed, 3 incomplete (crashed) */
    } r[PROTO_MAX_RECORDINGS_LISTED];
} msg_recording_list;

#define PROTO_MAX_SESSIONS_LISTED 32
typedef struct {
    uint8_t n;
    struct {
        uint32_t session_id;
        char scenario[SIM_NAME_LEN];
        uint8_t clients;
        uint32_t tick;
        uint8_t paused;
    } s[PROTO_MAX_SESSIONS_LISTED];
} msg_session_list;

/* The scenario library (--scenarios DIR): its .json files, by name. */
#define PROTO_MAX_SCENARIOS_LISTED 64
typedef struct {
    uint8_t n;
    struct {
        char file[PROTO_FILE_LEN + 1]; /* "s0-tower-lift.json" */
        char name[SIM_NAME_LEN];       /* the scenario's name */
        uint8_t n_cranes;
    } e[PROTO_MAX_SCENARIOS_LISTED];
} msg_scenario_list;

/* One session as an instructor sees it: scenario, state, seats and who holds them. The
 * join codes are filled for the admin only (empty for others). */
#define PROTO_MAX_SEATS_LISTED (SIM_MAX_CRANES + 3)
#define PROTO_MAX_HOLDERS 16
typedef enum {
    PROTO_SESSION_RUNNING = 0,
    PROTO_SESSION_PAUSED = 1,
    PROTO_SESSION_COMPLETE = 2, /* the lift was completed (it may still run) */
    PROTO_SESSION_ENDED = 3,
} proto_session_state;
typedef struct {
    uint32_t session_id;
    char scenario[SIM_NAME_LEN];
    uint8_t state; /* proto_session_state */
    uint8_t replay; /* 1: a replay session */
    uint32_t tick;
    uint8_t n_seats;
    struct {
        uint8_t role;            /* proto_role */
        char crane[SIM_ID_LEN];  /* operator seats: the crane id, else "" */
        char code[PROTO_CODE_LEN + 1];
        uint8_t capacity;
    } seat[PROTO_MAX_SEATS_LISTED];
    uint8_t n_holders; /* the members who hold a seat, across all seats */
    struct {
        uint8_t seat; /* index into seat[] */
        char name[PROTO_NAME_LEN + 1];
    } holder[PROTO_MAX_HOLDERS];
} msg_session_info;

/* What a client joining (or rejoining) mid-session has missed (catch_up.c): the hand signal
 * in force, whether the crane has answered it, and which targets are done. The server sends
 * it to the joining client right after the WELCOME, so its display is up to date at once;
 * the events after it bring the changes. */
#define PROTO_CU_SIGNAL 0x1u   /* a hand signal is in force (the fields below say which) */
#define PROTO_CU_ANSWERED 0x2u /* the crane answered it (the examiner's rule: at rest after a
                                * STOP, the signalled motion after a motion signal) */
#define PROTO_CU_SLOWLY 0x4u   /* it was given with MOVE SLOWLY */
#define PROTO_CU_COMPLETE 0x8u /* the task is complete: every target with a load is done */
#define PROTO_CU_KNOWN 0xFu
typedef struct {
    uint32_t tick;        /* the session tick this describes (the welcome's) */
    uint8_t flags;        /* PROTO_CU_* */
    uint8_t signal;       /* sim_signal; 0 without PROTO_CU_SIGNAL */
    uint32_t signal_tick; /* when it was given; 0 without PROTO_CU_SIGNAL */
    char signaller[PROTO_NAME_LEN + 1]; /* who gave it (the signal event's a); "" without */
    uint8_t n_targets;    /* the scenario's targets, 0..SIM_MAX_TARGETS */
    uint8_t done;         /* bit i: target i is complete (bits from n_targets up are 0) */
} msg_catch_up;

#define PROTO_MAX_ROSTER 16
typedef struct {
    uint8_t n;
    struct {
        uint32_t client_id;
        uint8_t role;
        int8_t crane;
        char name[PROTO_NAME_LEN + 1];
        uint16_t rtt_ms;
    } c[PROTO_MAX_ROSTER];
} msg_roster;

/* ------------------------------------------------------------------------------------------
 * Encoders and decoders, one pair per message. See the rules at the top.
 */
int proto_encode_hello(uint8_t *buf, size_t cap, const msg_hello *m);
int proto_decode_hello(const uint8_t *buf, size_t len, msg_hello *m);
int proto_encode_welcome(uint8_t *buf, size_t cap, const msg_welcome *m);
int proto_decode_welcome(const uint8_t *buf, size_t len, msg_welcome *m);
int proto_encode_reject(uint8_t *buf, size_t cap, const msg_reject *m);
int proto_decode_reject(const uint8_t *buf, size_t len, msg_reject *m);
int proto_encode_input(uint8_t *buf, size_t cap, const msg_input *m);
int proto_decode_input(const uint8_t *buf, size_t len, msg_input *m);
int proto_encode_ack(uint8_t *buf, size_t cap, const msg_ack *m);
int proto_decode_ack(const uint8_t *buf, size_t len, msg_ack *m);
int proto_encode_event(uint8_t *buf, size_t cap, const msg_event *m);
int proto_decode_event(const uint8_t *buf, size_t len, msg_event *m);
int proto_encode_signal(uint8_t *buf, size_t cap, const msg_signal *m);
int proto_decode_signal(const uint8_t *buf, size_t len, msg_signal *m);
int proto_encode_instructor(uint8_t *buf, size_t cap, const msg_instructor *m);
int proto_decode_instructor(const uint8_t *buf, size_t len, msg_instructor *m);
int proto_encode_list_request(uint8_t *buf, size_t cap);
int proto_decode_list_request(const uint8_t *buf, size_t len);
int proto_encode_session_list(uint8_t *buf, size_t cap, const msg_session_list *m);
int proto_decode_session_list(const uint8_t *buf, size_t len, msg_session_list *m);
int proto_encode_roster(uint8_t *buf, size_t cap, const msg_roster *m);
int proto_decode_roster(const uint8_t *buf, size_t len, msg_roster *m);
int proto_encode_replay_status(uint8_t *buf, size_t cap, const msg_replay_status *m);
int proto_decode_replay_status(const uint8_t *buf, size_t len, msg_replay_status *m);
int proto_encode_replay_marks(uint8_t *buf, size_t cap, const msg_replay_marks *m);
int proto_decode_replay_marks(const uint8_t *buf, size_t len, msg_replay_marks *m);
int proto_encode_recording_list(uint8_t *buf, size_t cap, const msg_recording_list *m);
int proto_decode_recording_list(const uint8_t *buf, size_t len, msg_recording_list *m);
int proto_encode_scenario_list(uint8_t *buf, size_t cap, const msg_scenario_list *m);
int proto_decode_scenario_list(const uint8_t *buf, size_t len, msg_scenario_list *m);
int proto_encode_session_info(uint8_t *buf, size_t cap, const msg_session_info *m);
int proto_decode_session_info(const uint8_t *buf, size_t len, msg_session_info *m);
int proto_encode_catch_up(uint8_t *buf, size_t cap, const msg_catch_up *m);
int proto_decode_catch_up(const uint8_t *buf, size_t len, msg_catch_up *m);
/* MSG_REPLAY_DEDUCTIONS is at most PROTO_MAX_DEDUCTIONS_MSG bytes: the header, n in two
 * bytes, and per deduction a gap of at most 8 bytes (steps stay below 2^53), the points and
 * two strings of one length byte and 65 bytes each. */
#define PROTO_MAX_DEDUCTIONS_MSG                                                                   \
    (4 + PROTO_MAX_DEDUCTIONS * (8 + 4 + 2 * (1 + PROTO_DEDUCTION_STR_MAX)))
int proto_encode_replay_deductions(uint8_t *buf, size_t cap, const msg_replay_deductions *m);
int proto_decode_replay_deductions(const uint8_t *buf, size_t len, msg_replay_deductions *m);

#ifdef __cplusplus
}
#endif
/* ------------------------------------------------------------------------------------------
 * The cookie handshake before ENet's connect (cookie.c, docs/protocol.md §2.1). A client
 * sends a COOKIE REQUEST datagram from the UDP port it will connect from, the server
 * answers with a COOKIE REPLY carrying a u32 cookie bound to that address, port and the
 * time, and the client passes the cookie as the data of its ENet connect. Both datagrams
 * start with 0xFF 0xFF, an ENet header that no ENet peer sends (peer id 0xFFF with the
 * compressed flag and session 3), then "CK", the kind and PROTO_COOKIE_VERSION.
 */
#define PROTO_COOKIE_VERSION 1
#define PROTO_COOKIE_REQUEST 1
#define PROTO_COOKIE_REPLY 2
#define PROTO_COOKIE_REQUEST_LEN 16 /* padded: the reply is never larger than the request */
#define PROTO_COOKIE_REPLY_LEN 12

/* 1 when the datagram starts with the cookie datagrams' 0xFF 0xFF (then it is not ENet's). */
int proto_is_cookie_datagram(const uint8_t *buf, size_t len);
/* A request into buf (cap >= PROTO_COOKIE_REQUEST_LEN): returns its length or PROTO_E*. */
int proto_encode_cookie_request(uint8_t *buf, size_t cap);
/* 0 when buf is exactly a request (padding zero), else PROTO_E*. */
int proto_decode_cookie_request(const uint8_t *buf, size_t len);
/* A reply carrying cookie into buf (cap >= PROTO_COOKIE_REPLY_LEN): its length or PROTO_E*. */
int proto_encode_cookie_reply(uint8_t *buf, size_t cap, uint32_t cookie);
/* 0 with *cookie when buf is exactly a reply, else PROTO_E*. */
int proto_decode_cookie_reply(const uint8_t *buf, size_t len, uint32_t *cookie);
typedef struct {
    uint32_t data;       /* the connect's data: the cookie */
    uint32_t channels;   /* channelCount */
    uint32_t connect_id; /* ENet's connectID (a retransmit repeats it) */
} proto_enet_connect_info;
/* Reads an ENet datagram addressed to no peer (the connect path): 1 with *out filled when it
 * is exactly one uncompressed CONNECT command; 0 when it is addressed to a peer (not this
 * function's business); PROTO_E* when it is addressed to no peer but is anything else (the
 * server drops it). out may be NULL. */
int proto_enet_connect(const uint8_t *buf, size_t len, proto_enet_connect_info *out);

#endif
