/*
 * sim.h: the public interface of common/, the deterministic crane simulation.
 *
 * Everything a server, a client or a tool needs from the simulation is declared here:
 * the scenario definition (static data loaded from JSON), the world state (the part that
 * changes every step), the per-step inputs, the events a step produces, and the functions
 * that load, step, hash and query a world.
 *
 * Rules that hold for every function in this header:
 *  - No clocks, no globals, no I/O except scenario_load_file() and sim_read_file() reading
 *    the file they are given.
 *    world_step() is a pure function of its arguments: the same binary fed the same inputs
 *    produces bit-identical states (check with world_hash()).
 *  - SI units everywhere (m, kg, s, N, rad). World frame right-handed, z up.
 *  - Functions that can fail return 0 on success or a negative SIM_E* code; the ones that
 *    read files also fill a caller's error buffer with a message naming the file and the
 *    JSON path.
 *  - Nothing allocates inside world_step().
 */
#ifndef CRANE_SIM_H
#define CRANE_SIM_H

#include <math.h> /* sqrt in the small vector helpers at the end */
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------------------------------
 * Errors
 */
#define SIM_ERRORS(X)                                                                              \
    X(SIM_OK, 0, "success")                                                                        \
    X(SIM_EINVAL, -1, "invalid argument")                                                          \
    X(SIM_ENOMEM, -2, "out of memory")                                                             \
    X(SIM_EIO, -3, "cannot read file")                                                             \
    X(SIM_EPARSE, -4, "malformed JSON")                                                            \
    X(SIM_ESCHEMA, -5, "scenario does not match the format")                                       \
    X(SIM_ELIMIT, -6, "scenario exceeds a built-in limit")                                         \
    X(SIM_ESCRIPT, -7, "malformed input script")                                                   \
    X(SIM_ENOTFOUND, -8, "no such id")

enum {
#define SIM_ERR_ENUM(name, val, text) name = val,
    SIM_ERRORS(SIM_ERR_ENUM)
#undef SIM_ERR_ENUM
};

/* Returns a static, human-readable text for a SIM_E* code (never NULL). */
const char *sim_strerror(int err);

/* Reads the whole file at path (a pipe too) into a malloc'd buffer, NUL-terminated after
 * its *len bytes; the caller frees it. Returns NULL with errno set when it cannot: the
 * open or read error, EFBIG for a file of more than max bytes, ENOMEM. */
char *sim_read_file(const char *path, size_t max, size_t *len);
#define SIM_FILE_MAX (64u << 20) /* the largest scenario, definition or script file read */

struct option; /* <getopt.h> */
/* The message for what getopt_long() refused on a program's command line, the one wording
 * every program uses: c is what getopt_long() returned (':' a missing value, '?' anything
 * else), opt its optopt, word the argument it stopped at (argv[optind - 1]) and opts the
 * table it was given. Writes "PROG: --NAME needs a value (see --help)" and the like into buf
 * (cap bytes, NUL-terminated); with prog NULL, the message without the "PROG: ". It takes
 * getopt's globals as arguments, so it reads none. */
void sim_option_error(char *buf, size_t cap, const char *prog, const struct option *opts, int c,
                      int opt, const char *word);

/* ------------------------------------------------------------------------------------------
 * Math
 */
typedef struct {
    double x, y, z;
} vec3;

/* One degree in radians. Files and displays speak degrees, the simulation radians: multiply
 * by SIM_DEG going in, divide going out. (The digits are M_PI's, which C11's <math.h> need
 * not define.) */
#define SIM_DEG (3.14159265358979323846 / 180.0)

/* Unit quaternion, w first. Rotates body-frame vectors into the world frame. */
typedef struct {
    double w, x, y, z;
} quat;

/* Rigid transform: p_world = rot * p_local + pos, with rot a row-major 3x3 matrix. */
typedef struct {
    double r[9];
    vec3 p;
} xform;

/* ------------------------------------------------------------------------------------------
 * Limits. Fixed-size arrays keep a world copyable and hashable and keep the step free of
 * allocation; the loader refuses a scenario that exceeds them with SIM_ELIMIT.
 */
#define SIM_ID_LEN 32
#define SIM_NAME_LEN 96
#define SIM_CONDITIONS_MAX 2048
#define SIM_MAX_CRANES 4
#define SIM_MAX_AXES 8   /* actuated degrees of freedom per crane, chain + hoists + rotator */
#define SIM_MAX_TIPS 4   /* rope attachment points per crane */
#define SIM_MAX_PARTS 16 /* collision / drawing boxes per crane */
#define SIM_MAX_CHARTS 4 /* load charts (boom configurations) per crane */
#define SIM_MAX_CHART_ROWS 48
#define SIM_MAX_BODIES 8 /* hook blocks and loads together */
#define SIM_MAX_ROPES 24 /* hoist ropes and sling legs together */
#define SIM_MAX_OBSTACLES 2048
#define SIM_MAX_TARGETS 8
#define SIM_MAX_VANTAGES 8
/* Sticking-friction anchors per body: one per contact point on the ground or a support, at
 * most SIM_CONTACT_PER_PAIR points per touching pair. The loader refuses a load that could
 * rest on more supports at once than these anchors cover (scenario_check.c). */
#define SIM_MAX_CONTACTS 24
#define SIM_CONTACT_PER_PAIR 4 /* contact points of one touching pair (manifold, contact.c) */
#define SIM_MAX_PAIRS 128      /* collision pairs in contact at once: refused at load beyond */
/* Events one world_step() can report: every pair ending and another starting, plus each
 * crane's limiter events, each target's completion and each axis reaching a limit, so a
 * scenario that passes the pair check never loses an event. */
#define SIM_MAX_EVENTS                                                                             \
    (2 * SIM_MAX_PAIRS + 3 * SIM_MAX_CRANES + SIM_MAX_TARGETS + SIM_MAX_CRANES * SIM_MAX_AXES)

/* ------------------------------------------------------------------------------------------
 * Scenario definition: static data, loaded once, never changed by world_step().
 */

typedef enum {
    AXIS_REVOLUTE = 0,  /* DH joint, variable theta */
    AXIS_PRISMATIC = 1, /* DH joint, variable d */
    AXIS_HOIST = 2,     /* winch: variable is the unstretched length of its ropes */
    AXIS_ROTATOR = 3,   /* hook rotation: variable is the yaw of the sling attachment points */
} axis_kind;

/* One actuated degree of freedom. DH axes (revolute, prismatic) form the crane's chain in
 * the order they appear, each one using Craig's modified convention (seed 000):
 *   T(i-1 -> i) = RotX(alpha) * TransX(a) * RotZ(theta) * TransZ(d)
 * where the axis's variable q adds to theta (revolute) or d (prismatic). */
typedef struct {
    char id[SIM_ID_LEN];
    axis_kind kind;
    double a, alpha, d, theta; /* DH constants (m, rad); unused for hoist and rotator */
    double q_min, q_max;       /* joint limits (rad or m) */
    double v_max;              /* speed at full lever (rad/s or m/s; hoist: m/s of rope) */
    double a_max;              /* acceleration limit (rad/s^2 or m/s^2) */
    double v_max_fast;         /* hoist: speed at full lever in the fast gear (SIM_SW_HOIST_FAST),
                                * 0 when the hoist has one gear */
    double q0;                 /* initial value */
    /* +1 when a positive rate increases the load moment, -1 when a negative rate does,
     * 0 when the axis does not change it. The load moment limiter blocks only the
     * increasing direction. For a hoist, q is rope length, so hoisting up (negative rate)
     * increases the moment: moment_sign = -1. */
    int moment_sign;
    /* cos and sin of alpha, filled by world_create() (trig_ready = 1) so the chain costs
     * one sin/cos per revolute joint per evaluation; loaders leave them zero. */
    double cos_alpha, sin_alpha;
    int trig_ready;
} axis_def;

typedef enum {
    PART_STRUCTURE = 0, /* tower, mast, boom, jib, girder, legs: collides with loads, hooks */
    PART_COUNTERWEIGHT = 1,
    PART_CAB = 2,
    PART_TRACKS = 3,
} part_kind;

/* A box fixed to a frame of the crane: frame -1 is the crane's base (after placement),
 * frame k is the frame after the k-th DH axis. */
typedef struct {
    char id[SIM_ID_LEN];
    part_kind kind;
    int frame;
    vec3 center; /* in the frame (m) */
    vec3 half;   /* half extents along the frame's axes (m) */
} part_def;

/* A rope attachment point on the crane (boom tip sheave, trolley, gantry cart pulley). */
typedef struct {
    char id[SIM_ID_LEN];
    int frame;   /* -1 base, k after the k-th DH axis */
    vec3 offset; /* in that frame (m) */
} tip_def;

/* A load chart: rated capacity (kg) against radius (m), radii ascending. Between listed
 * radii the next longer radius applies; beyond the last radius the capacity is zero. */
typedef struct {
    char id[SIM_ID_LEN];
    int rows;
    double radius_m[SIM_MAX_CHART_ROWS];
    double capacity_kg[SIM_MAX_CHART_ROWS];
} chart_def;

typedef enum {
    CRANE_TOWER = 0,
    CRANE_CRAWLER = 1,
    CRANE_GANTRY = 2,
    CRANE_KNUCKLE = 3,
    CRANE_MOBILE = 4,
} crane_family;

typedef struct {
    char id[SIM_ID_LEN];      /* scenario id of this crane, "C" in CSV columns C.radius_m */
    char model[SIM_NAME_LEN]; /* e.g. "Liebherr LR 1600/2 with superlift" */
    crane_family family;
    /* Placement on the site: the crane's base frame is RotZ(yaw) then a translation, then
     * the definition's own base offset (e.g. tower height). On a moving deck the deck's
     * motion is composed on top. */
    vec3 position;
    double yaw;
    vec3 base_offset;        /* from the placement to DH frame 0 (m) */
    double cos_yaw, sin_yaw; /* filled by world_create() (trig_ready = 1) */
    int trig_ready;
    int on_deck; /* 1 when the crane stands on the scenario's moving deck */

    int n_axes;
    axis_def axes[SIM_MAX_AXES];
    int n_tips;
    tip_def tips[SIM_MAX_TIPS];
    int n_parts;
    part_def parts[SIM_MAX_PARTS];

    /* Rated capacity (seed 004 eq. 3). radius_axis is the index of the slewing axis whose
     * z axis the radius is measured from, or -1 to measure from the base frame's z axis. */
    int radius_axis;
    int n_charts;
    chart_def charts[SIM_MAX_CHARTS];
    int chart;                 /* the configuration in use (index into charts) */
    double additional_mass_kg; /* e.g. auxiliary ball and runner, in the capacity sum */
} crane_def;

typedef enum {
    BODY_HOOK = 0, /* hook block: point mass, sphere for contact; may carry a rotator */
    BODY_LOAD = 1, /* rigid box with full inertia */
} body_kind;

typedef struct {
    char id[SIM_ID_LEN];
    body_kind kind;
    double mass_kg;         /* for a hook block: block + rigging hung on it */
    double rigging_mass_kg; /* part of mass_kg that is rigging (slings, shackles, spreader) */
    vec3 half;              /* load: box half extents (m); hook: x = sphere radius */
    vec3 inertia;           /* principal moments about the centre of mass (kg m^2), body axes */
    vec3 position;          /* initial centre of mass (m) */
    double yaw;             /* initial heading (rad) */
    double roll, pitch;     /* initial tilt (rad): orientation = RotZ(yaw) RotY(pitch) RotX(roll) */
    double drag_cd;         /* drag coefficient for wind (default 1.2 for a load, 1.0 hook) */
    double friction;        /* Coulomb friction coefficient against supports (default 0.5) */
    int crane;              /* hook: the crane whose rotator turns it (-1 none) */
    int rotator_axis;       /* hook: index of the AXIS_ROTATOR on that crane (-1 none) */
    /* Hook with a rotator: the most torque the rotator's drive gives (N m) to turn the block's
     * lower part (and with it the sling points) towards the rotator axis's value. 0 = the
     * default, 50 kN m. */
    double rotator_torque_nm;
} body_def;

typedef enum {
    END_TIP = 0,  /* a crane tip: a = crane, b = tip index */
    END_BODY = 1, /* a body: a = body index, point in body frame (hooks: rotated by yaw) */
} end_kind;

typedef struct {
    end_kind kind;
    int a, b;
    vec3 point;
} rope_end;

typedef enum {
    ROPE_HOIST = 0, /* length set by a hoist axis */
    ROPE_SLING = 1, /* fixed length */
} rope_kind;

typedef struct {
    char id[SIM_ID_LEN]; /* "R" in CSV column R.tension_n */
    rope_kind kind;
    rope_end top, bottom;
    int crane, hoist_axis;   /* ROPE_HOIST: the axis that sets the length */
    int falls;               /* parts of line between tip and block: stiffness x falls^2 ... */
    double length0;          /* initial unstretched length (m) for slings and as a default */
    int length_given;        /* sling: 1 when the scenario gave length0 (length_m): the
                              * prestretch keeps it, so a longer sling starts slack */
    double ea_n;             /* axial stiffness E*A of one line (N) */
    double damping_ratio;    /* axial damping as a ratio of critical (seed 003 eq. 20) */
    double damping_ns_per_m; /* axial damping coefficient of one line (N s/m, seed 002's
                              * d = 4000); when > 0 it replaces damping_ratio (then 0) */
    double mbl_n;            /* minimum breaking load (N), 0 = unknown */
    /* A sling the rigger hooks on and off (RIG_*): RIG_UNHOOKED starts off the hook and is
     * hooked on when the hook block is brought over its load within reach and held nearly
     * still; RIG_HOOKED starts on it. Both are unhooked when their load's target completes
     * (the member is set and secured). RIG_FIXED (0) stays on for good. */
    int rigging;
} rope_def;

#define RIG_FIXED 0
#define RIG_HOOKED 1
#define RIG_UNHOOKED 2

typedef enum {
    OBST_STRUCTURE = 0, /* existing structure, building, pipe rack: touching it is a collision */
    OBST_SUPPORT = 1,   /* truck bed, cribbing, target pad: loads may rest on it */
} obstacle_kind;

typedef struct {
    char id[SIM_ID_LEN];
    obstacle_kind kind;
    vec3 center;
    vec3 half;
    double yaw;
    /* 1: part of the vessel (its hull, its deck): the box is given where it is with the deck
     * level (t = 0) and moves with the scenario's deck, as a crane on_deck does; bodies
     * resting on it ride it. */
    int on_deck;
} obstacle_def;

typedef struct {
    char id[SIM_ID_LEN];
    int load;           /* body index of the load that should land here */
    vec3 position;      /* target centre of mass (m) */
    double yaw;         /* target heading (rad) */
    double pos_tol_m;   /* horizontal and vertical tolerance (m) */
    double yaw_tol_rad; /* heading tolerance (rad), modulo pi for symmetric loads */
    double settle_s;    /* how long the load must rest inside the tolerances (s) */
    /* 1: a place on the vessel's deck: position and yaw are given with the deck level (t = 0)
     * and move with the deck, as an on_deck obstacle does; the load rests there when it moves
     * with the deck (its speeds relative to the deck's under the rest speed). */
    int on_deck;
} target_def;

typedef struct {
    char id[SIM_ID_LEN];
    char role[SIM_ID_LEN]; /* "signal_ground", "signal_platform", "instructor", ... */
    vec3 position;
    vec3 look_at;
} vantage_def;

/* Prescribed deck motion (seed 003): heave z = A sin(2 pi t / T), roll and pitch likewise. */
typedef struct {
    int enabled;
    double heave_amp_m, heave_period_s;
    double roll_amp_rad, roll_period_s;
    double pitch_amp_rad, pitch_period_s;
    vec3 origin; /* point the deck rotates about (m) */
} deck_def;

/* Wind: a mean speed from a direction (where it blows towards, rad from +x,
 * counter-clockwise), plus three optional gust profiles along that direction, all
 * deterministic functions of the simulation time (common/wind.c, docs/scenario-format.md):
 *  - a sinusoidal gust (gust_amp_mps, gust_period_s), the oldest and simplest;
 *  - turbulence with the Kaimal spectrum (IEC 61400-1) of standard deviation
 *    turb_sigma_mps and integral length scale turb_length_m, from a seed;
 *  - one discrete gust that starts at gust_start_s (simulation time), rises to
 *    gust_peak_mps in gust_rise_s as 1 - cos, holds, and falls back the same way by
 *    gust_start_s + gust_duration_s. */
typedef struct {
    double speed_mps;
    double direction_rad;
    double gust_amp_mps;
    double gust_period_s;
    double air_density;
    double turb_sigma_mps; /* 0: no turbulence */
    double turb_length_m;  /* Kaimal length scale L (default 340.2 m = 8.1 x 42 m) */
    uint32_t turb_seed;
    double gust_start_s, gust_rise_s, gust_peak_mps, gust_duration_s; /* peak 0: none */
} wind_def;

/* Turbulence as a sum of WIND_TURB_N sines (Shinozuka's spectral representation): their
 * frequencies are the geometric centres of log-spaced cells from WIND_TURB_F_LO to
 * WIND_TURB_F_HI Hz, each carrying the Kaimal spectrum's exact variance over its cell, with
 * phases from the seed. Its variance is the Kaimal variance inside the band:
 * sigma^2 [(1 + 6 f_lo L/U)^(-2/3) - (1 + 6 f_hi L/U)^(-2/3)] (U the mean speed, at least
 * WIND_TURB_U_MIN). Slower changes than 1/f_lo belong to the mean an instructor sets. */
#define WIND_TURB_N 48
#define WIND_TURB_F_LO (1.0 / 600.0)
#define WIND_TURB_F_HI 2.0
#define WIND_TURB_U_MIN 1.0
#define WIND_TURB_L_DEFAULT 340.2

typedef struct {
    /* The wind_def fields this was made from (wind_turb_init() again when they change). */
    double sigma, length, mean;
    uint32_t seed;
    double f[WIND_TURB_N];     /* Hz */
    double amp[WIND_TURB_N];   /* m/s */
    double phase[WIND_TURB_N]; /* rad */
} wind_turb;

/* Heave compensation modes (seed 003 eq. 25 and 26). */
typedef enum {
    HEAVE_COMP_OFF = 0,
    HEAVE_COMP_CRANE = 1, /* joints move so the tip stays still */
    HEAVE_COMP_WINCH = 2, /* the winch pays out so the load stays still */
} heave_comp_mode;

/* A prescribed velocity profile for an axis, replacing its lever (seed 002 eq. 3.1.15):
 * v(t) = v_end/2 * (1 + tanh((t - t_mid)/tau)), followed with gain (1/s). */
typedef struct {
    int enabled;
    int crane, axis;
    double v_end, t_mid, tau, gain;
} profile_def;

typedef struct {
    char name[SIM_NAME_LEN];
    char description[256];
    char task[256];  /* /task/description: the lift in words, for the task briefing ("") */
    double dt;       /* physics step (s), default 1/120 (two steps per 60 Hz tick) */
    double gravity;  /* m/s^2, default 9.80665 */
    double ground_z; /* m */
    double ground_friction;
    double sway_damping_ratio; /* Caughey damping of the pendulum modes (seed 000 eq. 20) */

    int n_cranes;
    crane_def cranes[SIM_MAX_CRANES];
    int n_bodies;
    body_def bodies[SIM_MAX_BODIES];
    int n_ropes;
    rope_def ropes[SIM_MAX_ROPES];
    int n_obstacles;
    obstacle_def obstacles[SIM_MAX_OBSTACLES];
    int n_targets;
    target_def targets[SIM_MAX_TARGETS];
    int n_vantages;
    vantage_def vantages[SIM_MAX_VANTAGES];
    deck_def deck;
    wind_def wind;
    int n_profiles;
    profile_def profiles[SIM_MAX_AXES];

    /* Initial conditions. prestretch: ropes start stretched to carry the static load
     * (as if the load had been held where it is and let go). */
    int prestretch;
    heave_comp_mode heave_comp;
    double winch_comp_lag_s;

    /* The scenario's own timeline of conditions (/conditions): script lines of wind,
     * turbulence, gust and fault, one a line ('\n'), checked by the loader; "" for none.
     * A server plays them as instructor commands, crane-sim on its world. */
    char conditions[SIM_CONDITIONS_MAX];
} scenario;

/* Loads a scenario from a JSON file. Crane definitions referenced by path are resolved
 * relative to the scenario's folder. overrides (may be NULL, n_overrides 0) are
 * "JSONPATH=VALUE" strings applied to the resolved document before validation, e.g.
 * "/cranes/0/axes/1/v_max=0.5"; VALUE is JSON (a bare word is taken as a string).
 * On success fills *out and returns 0. On failure returns a negative SIM_E* code and
 * writes "FILE: /json/path: what is wrong" into err (errlen bytes, always terminated).
 * If resolved_json is not NULL, on success *resolved_json receives a malloc'd JSON text of
 * the whole resolved scenario (caller frees), so a server can send it to clients. */
int scenario_load_file(scenario *out, const char *path, const char *const *overrides,
                       int n_overrides, char **resolved_json, char *err, size_t errlen);

/* As scenario_load_file() but from a text in memory; name is used in messages and
 * base_dir (may be NULL) to resolve crane definition paths. */
int scenario_load_string(scenario *out, const char *text, size_t len, const char *name,
                         const char *base_dir, const char *const *overrides, int n_overrides,
                         char **resolved_json, char *err, size_t errlen);

/* Index of the crane / body / rope / target with this id, or -1. */
int scenario_find_crane(const scenario *s, const char *id);
int scenario_find_body(const scenario *s, const char *id);
int scenario_find_rope(const scenario *s, const char *id);
int scenario_find_axis(const crane_def *c, const char *id);

/* ------------------------------------------------------------------------------------------
 * Inputs for one step.
 */
typedef struct {
    double lever[SIM_MAX_AXES]; /* [-1, 1] per axis, in the order of crane_def.axes */
    uint32_t switches;          /* SIM_SW_* bits */
} crane_input;

#define SIM_SW_HALT 0x1u       /* "dog everything": all axes brake to rest */
#define SIM_SW_LMI_BYPASS 0x2u /* key-switch override of the load moment limiter (logged) */
/* The operator's selectors. They act when they change (world_step() compares them with the
 * previous step's), so a world operation (a script's heave_comp or chart line, an
 * instructor) that set the mode since stays in effect until the selector is moved again. */
#define SIM_SW_HEAVE_MASK                                                                          \
    0xCu /* bits 2-3: heave compensation 0 off, 1 crane, 2 winch (3 invalid) */
#define SIM_SW_HEAVE_SHIFT 2
#define SIM_SW_CONFIG_ALT 0x10u /* alternate configuration: the crane's second load chart */
#define SIM_SW_HOIST_FAST 0x20u /* hoists with a fast gear (axis v_max_fast) run on it */
#define SIM_SW_HORN 0x40u       /* the horn sounds while the key is held (no effect on the world;
                                 * the server tells every client: PEV_HORN) */
#define SIM_SW_KNOWN 0x7Fu      /* every defined bit; any other bit is refused on the wire */
/* 1 when sw holds only defined bits and a defined heave mode. */
static inline int sim_switches_valid(uint32_t sw)
{
    return (sw & ~SIM_SW_KNOWN) == 0 && (sw & SIM_SW_HEAVE_MASK) != SIM_SW_HEAVE_MASK;
}

typedef struct {
    crane_input crane[SIM_MAX_CRANES];
} world_inputs;

/* ------------------------------------------------------------------------------------------
 * Events
 */
typedef enum {
    EV_COLLISION = 0,
    EV_COLLISION_END,
    EV_COMPLETE,
    EV_OVERLOAD_WARNING,
    EV_OVERLOAD_CUTOUT,
    EV_OVERLOAD_CLEAR,
    EV_LIMIT_REACHED,
    EV__COUNT
} event_type;

/* Part names are "crane-id/part-id", "load-id", "hook-id", "obstacle-id", "ground". */
typedef struct {
    event_type type;
    uint64_t tick;
    char a[2 * SIM_ID_LEN + 2];
    char b[2 * SIM_ID_LEN + 2];
    vec3 point;   /* collision: contact point (m) */
    double value; /* collision: impact speed (m/s); overload: capacity %; */
} sim_event;

/* Name used on the wire, in JSON lines and in CSV: "collision", "collision_end", ... */
const char *sim_event_name(event_type t);

/* ------------------------------------------------------------------------------------------
 * World state
 */
typedef struct {
    double q[SIM_MAX_AXES];  /* axis values (rad, m; hoist: unstretched rope length) */
    double qd[SIM_MAX_AXES]; /* axis rates */
    double qdd[SIM_MAX_AXES];
    int at_limit[SIM_MAX_AXES];
    double capacity_pct; /* filtered, as the LMI shows it */
    double load_kg;      /* load the LMI measures (rope tension / g + additional) */
    double radius_m;
    int warning, cutout; /* LMI state */
    int chart;           /* active load chart (index into crane_def.charts) */
    uint32_t switches;
    double lmi_drift_pct; /* the LMI's load sensor reads this % too high (< 0: too low) */
} crane_state;

typedef struct {
    vec3 x; /* centre of mass (m) */
    vec3 v; /* velocity (m/s) */
    quat q; /* orientation (loads; a hook: its yaw about z, turned by its rotator) */
    vec3 w; /* angular velocity, world frame (rad/s); a hook's is about z only */
    /* Sticking-friction anchors, one per contact point on the ground or a support: anchor_code
     * names the support (collision participant code), anchor the point on the support, and
     * anchor_body the body's material point (body frame) that is held to it. */
    int n_contacts;
    int anchor_code[SIM_MAX_CONTACTS];
    vec3 anchor[SIM_MAX_CONTACTS];
    vec3 anchor_body[SIM_MAX_CONTACTS];
    double support_n; /* total normal force from supports and ground last step (N) */
    vec3 f, tau;      /* force and torque at the end of the last substep (reused) */
} body_state;

typedef struct {
    double tension_n;
    double length_m;  /* current geometric length (m) */
    double length0_m; /* current unstretched length (m) */
    int slack;
    int off_hook; /* a rigged sling that is not on the hook: it carries nothing */
} rope_state;

typedef struct {
    int a, b; /* collision participant codes (see world.c) */
} pair_state;

typedef struct {
    uint64_t tick;
    double t;
    wind_def wind; /* current wind (instructor may change it) */
    heave_comp_mode heave_comp;
    double winch_comp_lag_s;             /* heave compensation by the winch: its lag (s) */
    double hoist_ref[SIM_MAX_CRANES][3]; /* heave compensation by the crane: held tip (m) */
    int hoist_ref_valid[SIM_MAX_CRANES];
    crane_state crane[SIM_MAX_CRANES];
    body_state body[SIM_MAX_BODIES];
    rope_state rope[SIM_MAX_ROPES];
    int n_pairs;
    pair_state pairs[SIM_MAX_PAIRS];
    int completed[SIM_MAX_TARGETS];
    double settle_t[SIM_MAX_TARGETS];
    int paused;
    uint32_t faults;  /* count of steps where a non-finite state was caught and undone */
    int forces_valid; /* body f/tau hold the forces at the current positions */
} world_state;

typedef struct world world;

/* Creates a world from a loaded scenario (copied; the caller may free its own copy).
 * Returns NULL on allocation failure. Destroy with world_destroy(). */
world *world_create(const scenario *s);
void world_destroy(world *w); /* accepts NULL */

/* Puts the world back to its initial state. */
void world_reset(world *w);

/* Advances the world by dt seconds (dt > 0, normally the scenario's dt). Internally the
 * step is split into as many substeps as the stiffest rope or contact needs for stability;
 * the split depends only on the state, so the result stays deterministic.
 * Events produced during the step are appended to the world's event list (see
 * world_events()); the list is cleared at the start of each call. */
void world_step(world *w, const world_inputs *in, double dt);

/* Events of the last world_step(); *n receives their count. Valid until the next step. */
const sim_event *world_events(const world *w, int *n);

/* Read-only views. */
const scenario *world_scenario(const world *w);
const world_state *world_get_state(const world *w);

/* Replaces the state wholesale (replay, tests). The state is the whole of what changes:
 * a world created from the same scenario and given a saved state continues bit-identically. */
void world_set_state(world *w, const world_state *st);

/* Instructor-style changes. They take effect at the next step and are deterministic. */
void world_set_wind(world *w, const wind_def *wind);
/* The wind vector at the world's current time (m/s): mean, sinusoidal gust, turbulence and
 * discrete gust along the mean direction. The field is uniform in space, so this is also
 * what an anemometer on the jib or boom tip reads. */
vec3 world_wind_now(const world *w);
void world_set_heave_comp(world *w, heave_comp_mode mode, double lag_s);
void world_set_chart(world *w, int crane, int chart);
/* A drifting load sensor (an instructor's fault): the LMI of crane (-1: every crane) measures
 * the load pct % too high (negative: too low), and its warning and cut-out act on that
 * reading. pct in [-90, 900]; 0 clears it. Anything else is ignored. */
void world_set_lmi_drift(world *w, int crane, double pct);

/* 64-bit FNV-1a hash over the bytes of the state (positions, velocities, ropes, events so
 * far). Equal hashes after equal inputs are the determinism check. */
uint64_t world_hash(const world *w);

/* ------------------------------------------------------------------------------------------
 * Queries used by tools, clients and tests.
 */

/* Forward kinematics: transform of DH frame k of crane c (k = -1: base) at the current
 * state (time t matters on a moving deck). */
xform world_crane_frame(const world *w, int crane, int k);
/* World position of a crane tip. */
vec3 world_tip_position(const world *w, int crane, int tip);
/* Hook position of a crane: the body hung from its first hoist rope, or the rope's bottom
 * end when no hook block is present. */
vec3 world_hook_position(const world *w, int crane);
/* Total mechanical energy of the suspended bodies (kinetic + gravity + rope strain), J. */
double world_energy(const world *w);
/* Chart capacity (kg) of crane c at radius r with the chart c->chart (the scenario's; a
 * world's current one is its crane_state.chart, which world_set_chart() changes),
 * next-longer-radius rule. */
double sim_chart_capacity(const crane_def *c, double radius_m);

/* Inverse kinematics: finds axis values that put tip `tip` of crane c at `target`
 * (world frame), starting from the current values, within joint limits. Writes n_axes
 * values into q_out; returns 0 when the residual is under tol_m, SIM_EINVAL otherwise
 * (q_out then holds the best values found). */
int world_crane_ik(const world *w, int crane, int tip, vec3 target, double tol_m, double *q_out);

/* Forward kinematics on given axis values at time t, without touching the world. */
xform sim_kin_frame_at(const scenario *s, int crane, const double *q, double t, int k);
/* The moving deck's transform at time t (identity without a deck): a point of the vessel
 * (an on_deck obstacle) at p with the deck level is at xapply(deck, p) at t. */
xform sim_kin_deck_at(const scenario *s, double t);

/* ------------------------------------------------------------------------------------------
 * Time histories (seed 000's "time-history files"): the CSV that crane-sim and the headless
 * client write, with the columns DESIGN.md names, then extras. Formatting only: the caller
 * writes the text where it wants.
 */
typedef struct {
    double t;
    double radius_m[SIM_MAX_CRANES], capacity_pct[SIM_MAX_CRANES];
    vec3 hook[SIM_MAX_CRANES];
    double tension_n[SIM_MAX_ROPES];
    vec3 x[SIM_MAX_BODIES], v[SIM_MAX_BODIES];
    quat q[SIM_MAX_BODIES];
    double axis[SIM_MAX_CRANES][SIM_MAX_AXES];
} sim_history_row;

/* Writes the header line (no newline): t, then per crane C: C.radius_m, C.capacity_pct,
 * C.hook_x/y/z; per rope R: R.tension_n; per load L: L.x/y/z; then extras: per crane every
 * axis C.<axis-id>, per load L.vx/vy/vz/yaw_deg, per hook H.x/y/z. Ids with CSV syntax are
 * quoted. Returns the length, or -1 if it does not fit in cap (buf then unspecified). */
int sim_history_header(char *buf, size_t cap, const scenario *s);
/* Writes one row (no newline) in the header's order; numbers as %.9g, t as %.6f. Returns
 * the length, or -1 if it does not fit. */
int sim_history_format(char *buf, size_t cap, const scenario *s, const sim_history_row *r);
/* Fills a row from the world's current state. */
void sim_history_from_world(const world *w, sim_history_row *r);

/* JSON pieces for the event lines that crane-sim and the headless client write: a string
 * with quotes, backslashes and control characters escaped, and a number as %.9g (JSON has
 * no NaN or infinity: those become null). Each returns the length written into buf (NUL
 * terminated), or -1 if it does not fit in cap. */
int sim_json_string(char *buf, size_t cap, const char *s);
int sim_json_number(char *buf, size_t cap, double v);

/* ------------------------------------------------------------------------------------------
 * Input scripts (crane-sim, headless clients): a human-writable timed list of commands.
 * See docs/script-format.md. Lines:
 *   <t> lever <crane> <axis> <value>            set a lever until changed
 *   <t> ramp <crane> <axis> <value> <duration>  move a lever linearly to value
 *   <t> switch <crane> <halt|lmi_bypass|hoist_fast> <on|off>
 *   <t> switch <crane> heave <off|crane|winch>     the operator's selectors (SIM_SW_*)
 *   <t> switch <crane> config <base|alt>
 *   <t> wind <speed> <direction_deg> [gust_amp gust_period]
 *   <t> heave_comp <off|crane|winch> [lag_s]
 *   <t> chart <crane> <chart-id>
 *   <t> signal <name>                           a hand signal (clients) or a no-op (crane-sim)
 *   <t> turbulence <sigma_mps> [length_m [seed]]  Kaimal turbulence (0: off)
 *   <t> gust <peak_mps> <rise_s> <duration_s>   a discrete gust from t
 *   <t> fault <crane|all> <name> [pct]          an instructor's fault (docs/script-format.md)
 *   <t> pause | resume | reset                  instructor lines (headless instructor only)
 *   <t> open <file> | end_session [<id>]        the admin's lines (headless admin only)
 *   <t> end
 * '#' starts a comment. Times ascend.
 */
typedef enum {
    SCMD_LEVER = 0,
    SCMD_RAMP,
    SCMD_SWITCH,
    SCMD_WIND,
    SCMD_HEAVE_COMP,
    SCMD_CHART,
    SCMD_SIGNAL,
    SCMD_END,
    /* Instructor lines. crane-sim applies the wind ones and the LMI drift to the world;
     * the rest act only through a server (the headless instructor sends them). */
    SCMD_TURBULENCE, /* wind[0] sigma, wind[1] length scale (0: default), wind[2] seed */
    SCMD_GUST,       /* wind[0] peak, wind[1] rise, wind[2] duration; starts at t */
    SCMD_FAULT,      /* crane (-1: all), word = fault name, value = drift %, on = 1:
                      * announced to the crew (0: hidden, instructors only) */
    SCMD_PAUSE,
    SCMD_RESUME,
    SCMD_RESET,
    SCMD_OPEN,        /* the admin: word = library file */
    SCMD_END_SESSION, /* the admin: value = session id (0: the last one it opened) */
} script_cmd_kind;

typedef struct {
    double t;
    script_cmd_kind kind;
    int crane, axis; /* resolved indices (-1 when not used) */
    double value, duration;
    double wind[4]; /* speed, direction (rad), gust amp, gust period */
    int on;
    char word[SIM_ID_LEN]; /* signal name, chart id, switch name */
    int line;              /* source line for messages */
} script_cmd;

typedef struct {
    int n, cap;
    script_cmd *cmd;
    /* playback state */
    int next;
    double lever_from[SIM_MAX_CRANES][SIM_MAX_AXES];
    double lever_to[SIM_MAX_CRANES][SIM_MAX_AXES];
    double ramp_t0[SIM_MAX_CRANES][SIM_MAX_AXES];
    double ramp_dur[SIM_MAX_CRANES][SIM_MAX_AXES];
    uint32_t switches[SIM_MAX_CRANES];
    /* where the selectors start: the scenario's heave compensation and charts, as a
     * client's knobs do (docs/protocol.md 4.4), so "switch C heave off" turns off a mode
     * the scenario started with */
    uint32_t switches0[SIM_MAX_CRANES];
    int ended;
} script;

/* Parses a script text against a scenario (crane and axis ids are resolved). name is
 * used in messages ("name:LINE: what is wrong"). On success fills *out (free with
 * script_free()) and returns 0; on failure returns SIM_ESCRIPT and fills err. */
int script_parse(script *out, const char *text, size_t len, const char *name, const scenario *s,
                 char *err, size_t errlen);
void script_free(script *sc); /* accepts NULL and zeroed scripts */
/* Where crane's selectors start (SIM_SW_HEAVE_MASK, SIM_SW_CONFIG_ALT): the scenario's heave
 * compensation mode and, when the crane's chart is its second, the alternate configuration.
 * A script, a client and the server start there, so nothing changes until a knob moves. */
uint32_t script_initial_switches(const scenario *s, int crane);

/* Plays the script up to time t: fills the inputs' levers and switches and applies
 * environment commands (wind, heave compensation, chart) to w (may be NULL). Signal
 * commands reached are copied into signals (up to max_signals, may be NULL); returns how
 * many were reached. Deterministic. */
/* In detail: applies every command with time <= t not applied yet. Lever values are a
 * function of the commands applied and t only; calling with a t earlier than a command
 * already applied rewinds the playback (levers, switches, ended) and replays from the start,
 * so the levers are a pure function of (script, t). Environment commands go to w only when
 * they are reached, so after a rewind reset the world too. The return value is the number
 * of signals reached, but never more than max_signals when signals is not NULL (the rest
 * are dropped). Never allocates. */
int script_play(script *sc, double t, world_inputs *in, world *w, script_cmd *signals,
                int max_signals);

/* Standard hand signals (OSHA 29 CFR 1926 Subpart CC, Appendix A), in UPPER_SNAKE as
 * scripts, events and the wire spell them. The numbers are stable: new signals are only
 * ever appended. MOVE_SLOWLY is a modifier of a motion signal ("HOIST MOVE_SLOWLY"); a
 * script_cmd of kind SCMD_SIGNAL carries the signal number in axis, its name in word and
 * on = 1 when MOVE_SLOWLY modifies it. */
#define SIM_SIGNALS(X)                                                                             \
    X(SIG_STOP, "STOP")                                                                            \
    X(SIG_EMERGENCY_STOP, "EMERGENCY_STOP")                                                        \
    X(SIG_HOIST, "HOIST")                                                                          \
    X(SIG_LOWER, "LOWER")                                                                          \
    X(SIG_SWING_LEFT, "SWING_LEFT")                                                                \
    X(SIG_SWING_RIGHT, "SWING_RIGHT")                                                              \
    X(SIG_RAISE_BOOM, "RAISE_BOOM")                                                                \
    X(SIG_LOWER_BOOM, "LOWER_BOOM")                                                                \
    X(SIG_RAISE_BOOM_LOWER_LOAD, "RAISE_BOOM_LOWER_LOAD")                                          \
    X(SIG_LOWER_BOOM_RAISE_LOAD, "LOWER_BOOM_RAISE_LOAD")                                          \
    X(SIG_EXTEND_BOOM, "EXTEND_BOOM")                                                              \
    X(SIG_RETRACT_BOOM, "RETRACT_BOOM")                                                            \
    X(SIG_TROLLEY_IN, "TROLLEY_IN")                                                                \
    X(SIG_TROLLEY_OUT, "TROLLEY_OUT")                                                              \
    X(SIG_TRAVEL, "TRAVEL")                                                                        \
    X(SIG_DOG_EVERYTHING, "DOG_EVERYTHING")                                                        \
    X(SIG_MOVE_SLOWLY, "MOVE_SLOWLY")                                                              \
    X(SIG_USE_MAIN_HOIST, "USE_MAIN_HOIST")                                                        \
    X(SIG_USE_WHIPLINE, "USE_WHIPLINE")

typedef enum {
#define SIM_SIG_ENUM(name, text) name,
    SIM_SIGNALS(SIM_SIG_ENUM)
#undef SIM_SIG_ENUM
        SIG__COUNT
} sim_signal;

/* Name of signal i ("HOIST"), or NULL when i is not a signal number. */
const char *sim_signal_name(int i);
/* Number of the signal with this exact (case-sensitive) name, or -1. */
int sim_signal_find(const char *name);
/* 1 when the signal is a motion that MOVE_SLOWLY may modify, 0 otherwise. */
int sim_signal_is_motion(int i);

/* ------------------------------------------------------------------------------------------
 * Small vector helpers shared by the modules (inline, no state).
 */
static inline vec3 v3(double x, double y, double z)
{
    vec3 r = {x, y, z};
    return r;
}
/* The sums, lengths and rotations of sim_local.h's v3add, v3sub, v3len and qrot, written
 * the same way so that they give bit-identical results; for the modules above common/
 * (sim_local.h may define its own in terms of these). */
static inline vec3 sim_v3add(vec3 a, vec3 b)
{
    return v3(a.x + b.x, a.y + b.y, a.z + b.z);
}
static inline vec3 sim_v3sub(vec3 a, vec3 b)
{
    return v3(a.x - b.x, a.y - b.y, a.z - b.z);
}
static inline double sim_v3len(vec3 a)
{
    return sqrt(a.x * a.x + a.y * a.y + a.z * a.z);
}
/* Rotates v by the unit quaternion q: v + w t + u x t with t = 2 u x v. */
static inline vec3 sim_qrot(quat q, vec3 v)
{
    vec3 u = v3(q.x, q.y, q.z);
    vec3 uv = v3(u.y * v.z - u.z * v.y, u.z * v.x - u.x * v.z, u.x * v.y - u.y * v.x);
    vec3 t = v3(uv.x * 2.0, uv.y * 2.0, uv.z * 2.0);
    vec3 vt = sim_v3add(v, v3(t.x * q.w, t.y * q.w, t.z * q.w));
    return sim_v3add(vt, v3(u.y * t.z - u.z * t.y, u.z * t.x - u.x * t.z, u.x * t.y - u.y * t.x));
}

/* ------------------------------------------------------------------------------------------
 * Event lines (events_json.c): the one JSON-lines writer of crane-sim (runs and --replay)
 * and crane-client --events. The fields of each type: docs/crane-sim.md, "Events (JSON
 * lines)". Formatting only, no I/O.
 */
typedef struct {
    const char *type; /* sim_event_name(), or the server's name for its own types
                       * (proto_event_name()); it picks the extra fields; NULL: "unknown" */
    uint32_t seq;     /* the session's event number, from 1; 0: no "seq" (crane-sim) */
    uint64_t tick;
    double t;          /* s, tick x dt */
    const char *a, *b; /* NULL: "" */
    vec3 point;
    double value;
    int line; /* a script signal's line, from 1; 0: no "line" */
} sim_event_line;

/* Holds every line whose type, a and b are at most 2 * SIM_ID_LEN + 1 bytes (sim_event's,
 * the protocol's and the recorder's texts). */
#define SIM_EVENT_JSON_MAX 2048

/* Writes e as one JSON object (no newline) into buf: "seq" when e->seq > 0, "tick", "t",
 * "type", "a", "b", then the type's extra fields. Strings longer than 255 bytes are refused;
 * bytes that are not UTF-8 come out as U+FFFD (sim_utf8_repair()). Returns the length, or -1
 * if it does not fit in cap (buf is then ""). */
int sim_event_json(char *buf, size_t cap, const sim_event_line *e);

/* Copies s into buf with each ill-formed UTF-8 sequence (a stray byte, a cut sequence, an
 * overlong form, a surrogate, a code point above U+10FFFF) replaced by U+FFFD, one per
 * maximal ill-formed part as Unicode recommends. The result is at most 3 x strlen(s)
 * bytes. Returns its length, or -1 if it does not fit in cap (buf is then ""). */
int sim_utf8_repair(char *buf, size_t cap, const char *s);

/* ------------------------------------------------------------------------------------------
 * Wind profiles (wind.c): pure functions of a wind_def and the time, no state, no clock.
 */
/* Precomputes the turbulence of wd (its sigma, length scale, mean speed and seed). */
void wind_turb_init(wind_turb *wt, const wind_def *wd);
/* 1 when wt was made from wd's turbulence fields (else wind_turb_init() it again). */
int wind_turb_matches(const wind_turb *wt, const wind_def *wd);
/* The turbulent part of the speed at time t (m/s, mean 0); 0 without turbulence. */
double wind_turb_eval(const wind_turb *wt, double t);
/* The discrete gust's part of the speed at time t (m/s); 0 outside it. */
double wind_gust_eval(const wind_def *wd, double t);
/* The sinusoidal gust's part of the speed at time t (m/s). */
double wind_sine_eval(const wind_def *wd, double t);
/* The whole wind vector at t: (mean + the three gust parts) along the mean direction. wt
 * must match wd (wind_turb_matches()) or be NULL (no turbulence). */
vec3 wind_at(const wind_def *wd, const wind_turb *wt, double t);

#ifdef __cplusplus
}
#endif
#endif
