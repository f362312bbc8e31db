/*
 * assess.h: the public interface of assess/, the examiner. A session is scored the way an
 * examiner scores a practical crane exam: it starts with max_points and loses points for
 * what the operator did wrong, each loss (a deduction) with the step it happened at. The
 * rules are data in the scenario (its "assessment" object, docs/scenario-format.md); what
 * a scenario leaves out takes the defaults of assess_rules_default().
 *
 * The assessor is fed what a live session or a recording's player has after every physics
 * step: the world (its state, its inputs in effect, the events of the step) and the hand
 * signals given between steps. The same feed gives the same deductions, bit for bit, live
 * (crane-server) and offline (crane-server --debrief, from a recording).
 *
 * Rules that hold for every function here:
 *  - Depends on common/ only; no clocks, no globals, no I/O. Deterministic.
 *  - Nothing allocates after assess_create(); the lists are fixed-size and say when full.
 *  - Functions that can fail return 0 or a negative SIM_E* code and fill err (always
 *    terminated) with "NAME: /assessment/...: what is wrong".
 *  - cJSON is included by assess_rules.c only.
 */
#ifndef CRANE_ASSESS_H
#define CRANE_ASSESS_H

#include "sim.h"

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define AS_MAX_BANDS 8
#define AS_MAX_COURSE 32
#define AS_MAX_DEDUCTIONS 256
#define AS_MAX_SIGNALS 256
/* A deduction's text fits in an event's b field (2 * SIM_ID_LEN + 2 bytes). */
#define AS_TEXT_LEN (2 * SIM_ID_LEN + 2)

/* What a deduction is for. The names (assess_kind_name) are the event's a field, the
 * debrief's words and the keys of docs/scenario-format.md. */
#define AS_KINDS(X)                                                                                \
    X(AS_TIME, "time")                                                                             \
    X(AS_INCOMPLETE, "incomplete")                                                                 \
    X(AS_COLLISION, "collision")                                                                   \
    X(AS_LMI_WARNING, "lmi_warning")                                                               \
    X(AS_LMI_CUTOUT, "lmi_cutout")                                                                 \
    X(AS_LANDING_SWAY, "landing_sway")                                                             \
    X(AS_STOP_RESPONSE, "stop_response")                                                           \
    X(AS_MOTION_RESPONSE, "motion_response")                                                       \
    X(AS_BALL_KNOCKED, "ball_knocked")                                                             \
    X(AS_CHAIN_OFF_GROUND, "chain_off_ground")

typedef enum {
#define AS_KIND_ENUM(name, text) name,
    AS_KINDS(AS_KIND_ENUM)
#undef AS_KIND_ENUM
        AS_KIND__COUNT
} assess_kind;

/* "collision", ...; NULL for a number that is not a kind. */
const char *assess_kind_name(int kind);

/* A collision costs the points of the first band whose max_speed_mps is at least its impact
 * speed (bands ascend; the last one may be unbounded: INFINITY). */
typedef struct {
    double max_speed_mps;
    double points;
} as_band;

/* A course rule (the NCCCO-style practical course). ball_knocked: the first collision of
 * anything with obstacle `obstacle` (the ball on a pole) costs points, once; that collision
 * is scored by this rule only. chain_off_ground: while body `body`'s centre is inside the
 * plan-view rectangle region_min..region_max (the corridor), a chain of chain_length_m
 * hangs from the body's bottom and must touch the ground; each time it leaves the ground
 * there (or the body enters the corridor with it off the ground) costs points. */
typedef struct {
    assess_kind kind; /* AS_BALL_KNOCKED or AS_CHAIN_OFF_GROUND */
    char id[SIM_ID_LEN];
    int obstacle; /* ball_knocked: obstacle index */
    int body;     /* chain_off_ground: body index */
    double chain_length_m;
    double region_min[2], region_max[2];
    double points;
} as_course_rule;

typedef struct {
    double max_points;  /* the score before deductions (100) */
    double pass_points; /* the lowest passing score (70) */
    /* Time against the task's reference: each second beyond reference_s until the lift is
     * complete (or the session ends) costs time_points_per_s, at most time_max_points.
     * reference_s 0: not timed. */
    double reference_s, time_points_per_s, time_max_points;
    double incomplete_points; /* the session ended before the lift was complete */
    int n_bands;
    as_band bands[AS_MAX_BANDS];
    double lmi_warning_points, lmi_cutout_points; /* each warning / cut-out */
    /* A load landed while its hoist rope swung more than sway_limit_rad from the vertical. */
    double sway_limit_rad, sway_points;
    /* STOP (and DOG_EVERYTHING) and EMERGENCY_STOP: the crane must be at rest (every axis
     * slower than rest_fraction of its top speed) within the limit. */
    double stop_limit_s, estop_limit_s, stop_points, rest_fraction;
    /* A motion signal: the matching motion (that axis moving the signalled way faster than
     * motion_fraction of its top speed) within motion_limit_s; timed for the debrief until
     * motion_window_s or the next signal. */
    double motion_limit_s, motion_window_s, motion_points, motion_fraction;
    int n_course;
    as_course_rule course[AS_MAX_COURSE];
} as_rules;

/* The defaults (docs/scenario-format.md, "assessment"). */
void assess_rules_default(as_rules *r);

/* Reads the "assessment" object of a scenario's JSON text (the resolved one a session and
 * a recording carry) over the defaults; a text without one gives the defaults. Ids
 * (obstacles, bodies) are resolved against sc. name is for messages. Returns 0, or
 * SIM_EPARSE / SIM_ESCHEMA / SIM_ELIMIT with err filled. */
int assess_rules_parse(as_rules *out, const scenario *sc, const char *json, size_t len,
                       const char *name, char *err, size_t errlen);

/* ------------------------------------------------------------------------------------------
 * The assessor.
 */
typedef struct {
    uint64_t tick; /* the step it happened at (time = tick x dt) */
    assess_kind kind;
    double points;
    double value; /* collision: impact speed (m/s); sway: angle (rad); responses: seconds */
    vec3 point;   /* where (collision point, hook, load), m */
    char text[AS_TEXT_LEN]; /* "truck_cab / bundle at 0.42 m/s", ... */
} as_deduction;

/* A hand signal and the operator's response to it, for the debrief's timeline. */
typedef struct {
    uint64_t tick; /* when it was given */
    int signal;    /* sim_signal */
    int timed;     /* 1: a STOP or a motion signal, whose response is timed */
    int answered;  /* the response came (response_tick is valid) */
    uint64_t response_tick;
    uint64_t end_tick; /* when its timing ended: the response, the next signal, the end of
                        * the motion window or of the session (0 while it goes on) */
    int late;          /* a deduction was made for it */
} as_signal;

typedef struct assess assess;

/* Creates an assessor for a world of scenario sc (copied pointers: sc must outlive it) with
 * rules r (copied). Returns NULL when out of memory. */
assess *assess_create(const scenario *sc, const as_rules *r);
void assess_destroy(assess *a); /* accepts NULL */

/* A hand signal (sim_signal number) given while the world is at `tick`, before its next
 * step. Signals that are not timed are listed but not scored. */
void assess_signal(assess *a, uint64_t tick, int signal);

/* After every world_step() of w: reads its state and world_events(). Returns how many
 * deductions this step added (the newest at the end of assess_deductions()). */
int assess_step(assess *a, const world *w);

/* The session ended with w as it is: the time and incomplete rules, and the STOPs still
 * unanswered. Returns how many deductions it added. Call once; later steps are ignored. */
int assess_finish(assess *a, const world *w);

/* Every deduction so far, in step order; valid until the next call. */
const as_deduction *assess_deductions(const assess *a, int *n);
/* Every signal so far, in order. */
const as_signal *assess_signals(const assess *a, int *n);
/* max_points minus the deductions, not below 0. */
double assess_score(const assess *a);
/* 1 when the score passes (at least pass_points). */
int assess_passed(const assess *a);
/* The tick the lift was completed at, or 0 when it was not (yet). */
uint64_t assess_completed_tick(const assess *a);
/* Deductions and signals dropped because a list was full. */
int assess_dropped(const assess *a);
const as_rules *assess_rules(const assess *a);

/* The sway angle of a crane's first hoist rope from the vertical (rad), from the rope's
 * top and bottom points; 0 when the crane has none. */
double assess_sway_angle(const world *w, int crane);

#ifdef __cplusplus
}
#endif
#endif
