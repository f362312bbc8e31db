/*
 * record.h: the public interface of record/, the recording format: one file per session
 * that holds what is needed to re-simulate it bit-identically and to show it again as the
 * live viewers saw it. The server writes it, crane-sim writes and replays it, the server's
 * replay sessions play it. docs/recording.md describes the file byte by byte.
 *
 * A recording is a header (the resolved scenario JSON, the seats, the rates), then a run of
 * self-delimiting chunks, each with its CRC-32: records of the inputs that changed at each
 * physics step, the world operations an instructor or a script made (wind, reset, ...), the
 * events the clients were sent, a state hash every hash_steps and a keyframe (the whole
 * world_state and the inputs in effect) every keyframe_steps. A clean close adds an index
 * and a fixed trailer; a file without them (a crash) is scanned instead.
 *
 * Steps: "step n" is the world whose tick is n. At step n a player first checks the hash or
 * restores the keyframe stored for n, then applies the operations recorded for n, in
 * order, then the inputs recorded for n, then calls world_step() (tick n -> n + 1). A writer
 * is fed in the same order. Events carry the tick they were sent with.
 *
 * Rules that hold for every function here:
 *  - No clocks and no sockets: a caller that wants a wall-clock time in the header puts it
 *    there; a writer is flushed when its caller says so.
 *  - Functions that can fail return 0 or a negative REC_E* code, and fill a caller's error
 *    buffer (always terminated) with "FILE: offset N, chunk K: what is wrong" where a place
 *    in the file is to blame.
 *  - Readers take untrusted bytes: a damaged or truncated file never makes them read out of
 *    bounds; it ends the usable part of the recording at the last intact chunk.
 *  - One thread per writer, reader or player; they share nothing.
 *  - zstd is included by one file only (record/rec_zstd.c).
 */
#ifndef CRANE_RECORD_H
#define CRANE_RECORD_H

#include "sim.h"

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define REC_FORMAT_VERSION 2
#define REC_KEYFRAME_STEPS_DEFAULT 14400 /* 120 s at dt = 1/120 */
#define REC_HASH_STEPS_DEFAULT 1200      /* 10 s at dt = 1/120 */

#define REC_ERRORS(X)                                                                              \
    X(REC_OK, 0, "success")                                                                        \
    X(REC_EINVAL, -1, "invalid argument")                                                          \
    X(REC_ENOMEM, -2, "out of memory")                                                             \
    X(REC_EIO, -3, "cannot read or write the recording")                                           \
    X(REC_EFORMAT, -4, "not a recording")                                                          \
    X(REC_EVERSION, -5, "recording format version not supported")                                  \
    X(REC_ECORRUPT, -6, "damaged recording")                                                       \
    X(REC_ESCENARIO, -7, "the recording's scenario does not load")                                 \
    X(REC_ERANGE, -8, "outside the recorded steps")                                                \
    X(REC_ESTATE, -9, "keyframes of another build's state layout")

enum {
#define REC_ERR_ENUM(name, val, text) name = val,
    REC_ERRORS(REC_ERR_ENUM)
#undef REC_ERR_ENUM
};

/* Static text for a REC_E* code (never NULL). */
const char *rec_strerror(int err);

/* ------------------------------------------------------------------------------------------
 * Header
 */
#define REC_MAX_SEATS 8
#define REC_BUILD_LEN 64
#define REC_PARENT_LEN 256

typedef struct {
    uint8_t role; /* the protocol's role numbers: 1 operator, 2 signal, 3 instructor, 4 observer */
    int8_t crane; /* operator seats: crane index, else -1 */
    uint8_t capacity;
} rec_seat;

typedef struct {
    uint32_t format_version;      /* reader: from the file; writer: ignored (REC_FORMAT_VERSION) */
    uint32_t protocol_version;    /* the wire protocol of the server that recorded */
    char build_id[REC_BUILD_LEN]; /* e.g. the git commit; a different build replays with a
                                   * warning (rec_reader_info().other_build) */
    uint32_t state_size;          /* reader: sizeof(world_state) of the writing build */
    uint32_t session_id;
    uint64_t start_unix_ms;      /* the caller's wall clock at the start, 0 = unknown */
    char parent[REC_PARENT_LEN]; /* branch: the recording this one started from, "" none */
    uint64_t parent_step;        /* branch: the step of the parent it started from */
    double tick_hz;              /* server tick rate (crane-sim: 0) */
    double dt;                   /* physics step (s) */
    uint32_t keyframe_steps;     /* writer: 0 = REC_KEYFRAME_STEPS_DEFAULT */
    uint32_t hash_steps;         /* writer: 0 = REC_HASH_STEPS_DEFAULT */
    int n_seats;
    rec_seat seats[REC_MAX_SEATS];
    /* The resolved scenario JSON (scenario_load_string() re-creates the world from it).
     * Writer: the caller's text, copied. Reader: owned by the reader, NUL-terminated. */
    const char *scenario_json;
    size_t scenario_len;
} rec_header;

/* ------------------------------------------------------------------------------------------
 * Records
 */
typedef enum {
    REC_OP_WIND = 1,       /* world_set_wind(wind) */
    REC_OP_HEAVE_COMP = 2, /* world_set_heave_comp(mode, lag_s) */
    REC_OP_CHART = 3,      /* world_set_chart(crane, chart) */
    REC_OP_RESET = 4,      /* world_reset(), then the tick set back to the step's (the tick
                            * never goes back: the server's reset keeps it running) */
    /* 5 is the wire form of a wind with gusts (read back as REC_OP_WIND). */
    REC_OP_LMI_DRIFT = 6,  /* world_set_lmi_drift(crane, drift_pct) */
} rec_op_kind;

typedef struct {
    rec_op_kind kind;
    wind_def wind;
    int mode;
    double lag_s;
    int crane, chart;
    double drift_pct; /* REC_OP_LMI_DRIFT */
} rec_op;

#define REC_TEXT_LEN (2 * SIM_ID_LEN + 2)

/* An event as the clients were sent it (the protocol's event types, docs/protocol.md). */
typedef struct {
    uint64_t tick;
    uint32_t seq; /* the session's event sequence number */
    uint8_t type; /* proto_event_type (sim events: their event_type) */
    char a[REC_TEXT_LEN];
    char b[REC_TEXT_LEN];
    vec3 point;
    double value;
} rec_event;

/* ------------------------------------------------------------------------------------------
 * Writer. Nothing it does after rec_writer_open() allocates; a write error (disk full, a
 * file size limit) is sticky: every later call is a no-op, rec_writer_error() says what
 * happened, and what was flushed before stays readable.
 */
typedef struct rec_writer rec_writer;

/* Creates the file at path (refused if it exists), writes the header and a first keyframe
 * of w's current state with the inputs in (NULL: all neutral) at w's tick, and flushes.
 * Returns 0 and *out, or a REC_E* code with err filled. The header's strings are copied. */
int rec_writer_open(rec_writer **out, const char *path, const rec_header *h, const world *w,
                    const world_inputs *in, char *err, size_t errlen);

/* The inputs step `step` uses; recorded only where they differ from the last ones recorded
 * (per crane). Levers that are a multiple of 1/32767, as the wire's are, take 2 bytes or
 * less; others are kept exactly too. */
void rec_writer_inputs(rec_writer *wr, uint64_t step, const world_inputs *in);
/* A world operation applied at step `step`, before its inputs. */
void rec_writer_op(rec_writer *wr, uint64_t step, const rec_op *op);
/* An event sent to the clients. */
void rec_writer_event(rec_writer *wr, const rec_event *ev);
/* Call after every world_step() of the recorded world: stores the state hash every
 * hash_steps and a keyframe (state and the inputs last recorded) every keyframe_steps of
 * w's tick. */
void rec_writer_after_step(rec_writer *wr, const world *w);
/* Writes what is buffered as a chunk. Call at least once a second (a crash then loses at
 * most that second); the writer also flushes by itself when its buffer fills. Returns 0,
 * or the sticky REC_EIO. */
int rec_writer_flush(rec_writer *wr);
/* 0, or the sticky error with its message ("FILE: write at offset N: No space left on
 * device") in msg; msg may be NULL. */
int rec_writer_error(const rec_writer *wr, char *msg, size_t msglen);
/* Bytes in the file so far. */
uint64_t rec_writer_bytes(const rec_writer *wr);
/* Flushes, writes the index and the trailer (last_step: the last step reached), closes the
 * file and frees the writer (NULL accepted). Returns 0 or the error that stopped it. */
int rec_writer_close(rec_writer *wr, uint64_t last_step);

/* ------------------------------------------------------------------------------------------
 * Reader: the header, what the file holds, and every event, read at open.
 */
typedef struct rec_reader rec_reader;

typedef struct {
    uint64_t first_step; /* the first keyframe's step */
    uint64_t last_step;  /* the last step the intact part reaches */
    int closed;          /* written to the end and closed (index and trailer found) */
    int damaged;         /* a damaged or truncated chunk ended the intact part */
    char damage[256];    /* where and what, when damaged ("offset N, chunk K: ...") */
    int other_build;     /* build_id differs from the reader's (a warning) */
    int n_chunks, n_keyframes, n_hashes, n_events, n_inputs, n_ops;
    int n_plain_data; /* data chunks stored as they are, not through the data stream */
    uint64_t file_bytes;
} rec_info;

/* Opens and checks a recording: the header, then the index (or a scan of every chunk when
 * there is none or it does not match). A damaged chunk is not an error: the recording ends
 * before it and info.damaged says where. Fails (REC_EFORMAT, REC_EVERSION, REC_ECORRUPT,
 * REC_EIO) only when the header itself is unusable. build_id (may be NULL) is the reader's
 * own, for the other_build warning. */
int rec_reader_open(rec_reader **out, const char *path, const char *build_id, char *err,
                    size_t errlen);
/* The same from bytes in memory (copied); name is used in messages. */
int rec_reader_open_mem(rec_reader **out, const uint8_t *buf, size_t len, const char *name,
                        const char *build_id, char *err, size_t errlen);
void rec_reader_close(rec_reader *r); /* accepts NULL */

const rec_header *rec_reader_header(const rec_reader *r);
const rec_info *rec_reader_info(const rec_reader *r);
/* Every event of the intact part in file order (ascending tick); valid until close. */
const rec_event *rec_reader_events(const rec_reader *r, int *n);

/* ------------------------------------------------------------------------------------------
 * Player: re-simulates a recording. It borrows the reader (close the player first).
 */
typedef struct rec_player rec_player;

typedef struct {
    int hash_checked; /* a hash was stored for the new step and compared */
    int diverged;     /* ... and it differed */
    uint64_t expected, actual;
    const rec_event *events; /* recorded events with the new tick (may be 0 of them) */
    int n_events;
} rec_step_result;

/* Loads the header's scenario, creates the world and puts it at the first keyframe.
 * REC_ESCENARIO (the loader's message in err), REC_ESTATE when the keyframes come from a
 * build whose world_state differs and the recording does not start at tick 0 of its
 * scenario (then a replay from the scenario's initial state is impossible). */
int rec_player_create(rec_player **out, rec_reader *r, char *err, size_t errlen);
void rec_player_destroy(rec_player *p); /* accepts NULL */

/* The world being replayed (its tick is the current step). The caller may read it and take
 * snapshots of it; it must not step it or change it. */
world *rec_player_world(rec_player *p);
/* The inputs in effect at the current step (the last ones applied). */
const world_inputs *rec_player_inputs(const rec_player *p);
uint64_t rec_player_step_now(const rec_player *p);

/* Goes to `step` (first_step..last_step): restores the nearest keyframe at or before it and
 * re-simulates forward. Returns 0, or REC_ERANGE (nothing changed). */
int rec_player_seek(rec_player *p, uint64_t step);
/* One physics step from the current one: operations and inputs of the step, world_step(),
 * then the hash check for the new step. Returns 0 with *res filled, or REC_ERANGE at
 * last_step (nothing changed). */
int rec_player_advance(rec_player *p, rec_step_result *res);
/* Divergences found so far (stored hashes that did not match). */
int rec_player_divergences(const rec_player *p);

#ifdef __cplusplus
}
#endif
#endif
