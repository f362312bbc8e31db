/*
 * sim_local.h: internals shared by the simulation files of common/. No other folder
 * includes it. Small inline vector, quaternion and transform helpers, the world struct
 * itself, and the functions the files of the simulation call in each other.
 *
 * A function's prefix names its file: world_* is in world.c, scenario_* in scenario*.c
 * (scenario_find_* in scenario_find.c), script_* in script.c, sim_<file>_* in <file>.c
 * (sim_kin_* kinematics.c, sim_dyn_* dynamics.c, sim_grid_* grid.c, sim_collision_*
 * collision.c, sim_contact_* contact.c, sim_chart_* chart.c, sim_event_* events.c, sim_signal_*
 * signals.c, sim_history_* history.c), and a bare sim_ (sim_strerror, sim_read_file) is sim.c's.
 *
 * Calls run one way: world.c -> {chart, collision, dynamics, kinematics, grid, events};
 * chart.c -> {kinematics, events}; collision.c -> {grid, kinematics, events, contact}; dynamics.c
 * -> {grid, contact, kinematics (the deck), collision (the boxes of bodies and obstacles)};
 * grid.c -> kinematics (the reach of the deck); kinematics.c, contact.c and events.c call no
 * other file. history.c reads a world through the world_*
 * queries of sim.h. The scenario loader (scenario*.c, its internals in scenario_local.h)
 * produces a scenario struct and uses kinematics.c and collision.c for geometry; script.c
 * uses scenario_find.c.
 */
#ifndef CRANE_SIM_LOCAL_H
#define CRANE_SIM_LOCAL_H

#include "sim.h"

#include <math.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static inline vec3 v3add(vec3 a, vec3 b)
{
    return v3(a.x + b.x, a.y + b.y, a.z + b.z);
}
static inline vec3 v3sub(vec3 a, vec3 b)
{
    return v3(a.x - b.x, a.y - b.y, a.z - b.z);
}
static inline vec3 v3scale(vec3 a, double s)
{
    return v3(a.x * s, a.y * s, a.z * s);
}
static inline vec3 v3madd(vec3 a, vec3 b, double s)
{
    return v3(a.x + b.x * s, a.y + b.y * s, a.z + b.z * s);
}
static inline double v3dot(vec3 a, vec3 b)
{
    return a.x * b.x + a.y * b.y + a.z * b.z;
}
static inline vec3 v3cross(vec3 a, vec3 b)
{
    return v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
/* x limited to [lo, hi] by comparisons, which the compiler keeps inline; fmin and fmax are
 * library calls unless NaNs may be ignored. A NaN x stays NaN. */
static inline double sim_clamp(double x, double lo, double hi)
{
    return x < lo ? lo : x > hi ? hi : x;
}
static inline double v3len(vec3 a)
{
    return sqrt(v3dot(a, a));
}
static inline vec3 v3norm(vec3 a)
{
    double l = v3len(a);
    return l > 0 ? v3scale(a, 1.0 / l) : v3(0, 0, 0);
}
static inline int v3finite(vec3 a)
{
    return isfinite(a.x) && isfinite(a.y) && isfinite(a.z);
}

static inline quat qident(void)
{
    quat q = {1, 0, 0, 0};
    return q;
}
static inline quat qmul(quat a, quat b)
{
    quat r = {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
              a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
              a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
              a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
    return r;
}
static inline quat qnorm(quat q)
{
    double l = sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    quat r = {q.w / l, q.x / l, q.y / l, q.z / l};
    return r;
}
static inline quat qaxis(vec3 axis, double angle)
{
    vec3 u = v3norm(axis);
    double s = sin(0.5 * angle);
    quat r = {cos(0.5 * angle), u.x * s, u.y * s, u.z * s};
    return r;
}
static inline quat qyaw(double yaw)
{
    return qaxis(v3(0, 0, 1), yaw);
}
/* Rotates v by q. */
static inline vec3 qrot(quat q, vec3 v)
{
    vec3 u = v3(q.x, q.y, q.z);
    vec3 t = v3scale(v3cross(u, v), 2.0);
    return v3add(v3add(v, v3scale(t, q.w)), v3cross(u, t));
}
/* Rotates v by the inverse of q. */
static inline vec3 qrotinv(quat q, vec3 v)
{
    quat c = {q.w, -q.x, -q.y, -q.z};
    return qrot(c, v);
}
/* Heading of q: the yaw of its body x axis projected on the ground plane. */
static inline double qheading(quat q)
{
    vec3 x = qrot(q, v3(1, 0, 0));
    return atan2(x.y, x.x);
}

static inline xform xident(void)
{
    xform t = {{1, 0, 0, 0, 1, 0, 0, 0, 1}, {0, 0, 0}};
    return t;
}
static inline vec3 xrotv(const xform *t, vec3 v)
{
    return v3(t->r[0] * v.x + t->r[1] * v.y + t->r[2] * v.z,
              t->r[3] * v.x + t->r[4] * v.y + t->r[5] * v.z,
              t->r[6] * v.x + t->r[7] * v.y + t->r[8] * v.z);
}
static inline vec3 xapply(const xform *t, vec3 v)
{
    return v3add(xrotv(t, v), t->p);
}
static inline xform xmul(const xform *a, const xform *b)
{
    xform r;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            r.r[i * 3 + j] = a->r[i * 3 + 0] * b->r[0 * 3 + j] + a->r[i * 3 + 1] * b->r[1 * 3 + j] +
                             a->r[i * 3 + 2] * b->r[2 * 3 + j];
    r.p = xapply(a, b->p);
    return r;
}
static inline xform xrotz(double a)
{
    double c = cos(a), s = sin(a);
    xform t = {{c, -s, 0, s, c, 0, 0, 0, 1}, {0, 0, 0}};
    return t;
}
static inline xform xrotx(double a)
{
    double c = cos(a), s = sin(a);
    xform t = {{1, 0, 0, 0, c, -s, 0, s, c}, {0, 0, 0}};
    return t;
}
static inline xform xroty(double a)
{
    double c = cos(a), s = sin(a);
    xform t = {{c, 0, s, 0, 1, 0, -s, 0, c}, {0, 0, 0}};
    return t;
}
static inline xform xtrans(vec3 p)
{
    xform t = xident();
    t.p = p;
    return t;
}
/* Column k of the rotation: the frame's k-th axis in world coordinates. */
static inline vec3 xaxis(const xform *t, int k)
{
    return v3(t->r[k], t->r[3 + k], t->r[6 + k]);
}

/* Copies a string into a fixed buffer, always terminated; returns 0, or -1 if truncated. */
static inline int sim_strlcpy(char *dst, const char *src, size_t n)
{
    size_t l = strlen(src);
    if (l >= n) {
        memcpy(dst, src, n - 1);
        dst[n - 1] = '\0';
        return -1;
    }
    memcpy(dst, src, l + 1);
    return 0;
}

/* 1 for the axes that make the DH chain (revolute and prismatic), 0 for hoists and
 * rotators. */
static inline int sim_axis_is_dh(axis_kind k)
{
    return k == AXIS_REVOLUTE || k == AXIS_PRISMATIC;
}

/* ------------------------------------------------------------------------------------------
 * The world (opaque outside common/).
 */

/* An oriented box: centre, unit axes, half extents and its bounding-sphere radius |h|. */
typedef struct {
    vec3 c;
    vec3 ax[3];
    vec3 h;
    double r;
} sim_obb;

/* Uniform grid over the site for the static obstacles: cell -> obstacle indices (CSR). */
typedef struct {
    double x0, y0, cell;
    int nx, ny;
    int *start; /* nx*ny + 1 */
    int *items;
    int n_items;
    int n_obst;
    double *cs;      /* per obstacle: cos and sin of its yaw */
    vec3 *lo, *hi;   /* per obstacle: world bounding box */
    unsigned *stamp; /* per obstacle, for de-duplicating a query */
    unsigned stamp_now;
} sim_grid;

/* All DH frames of one crane (see sim_kin_frames()). */
typedef struct {
    xform f[SIM_MAX_AXES + 1];
} sim_frameset;

/* Per-substep kinematic snapshot of the cranes: tip positions and velocities. */
typedef struct {
    vec3 tip[SIM_MAX_CRANES][SIM_MAX_TIPS];
    vec3 tipv[SIM_MAX_CRANES][SIM_MAX_TIPS];
    vec3 tipw[SIM_MAX_CRANES][SIM_MAX_TIPS]; /* angular velocity of the tip's frame */
} sim_kin;

/* The events of one step (events.c). */
typedef struct {
    sim_event ev[SIM_MAX_EVENTS];
    int n;
    int dropped; /* events past SIM_MAX_EVENTS in the step, not reported */
} sim_event_list;

/* Collision participants (collision.c names them, dynamics.c keys friction anchors by
 * them): kind in the top byte, then crane and index. Never 0. */
enum { SIM_P_GROUND = 1, SIM_P_OBST = 2, SIM_P_BODY = 3, SIM_P_PART = 4 };
#define SIM_PCODE(kind, a, b) (((kind) << 24) | ((a) << 16) | (b))

/* A contact manifold (contact.c): the unit normal n, pointing from the second solid towards
 * the first (the way to push the first out), and np points with their depths (m). */
#define SIM_MANIFOLD_MAX 8
typedef struct {
    vec3 n;
    int np;
    vec3 p[SIM_MANIFOLD_MAX];
    double depth[SIM_MANIFOLD_MAX];
    /* Where the points came from (sim_contact_box_box()): 1 the first box's face ref_axis
     * (clipped against it), 2 the second's, 3 the edge pair ref_axis = 3 ia + ib, 0 anything
     * else. */
    int ref, ref_axis;
} sim_manifold;

/* A contact of a box pair kept for the rest of a step (dynamics.c): the reference face (s
 * times axis k of the first box, ref_is_a 1, or of the second, 0) and the incident box's
 * points as fixed in its own axes from its centre; or (ref_is_a -1) the edge pair k = 3 ia +
 * ib. epoch is w->mf_epoch when it was made; another value means none. */
typedef struct {
    uint64_t epoch;
    int ref_is_a, k;
    double s;
    int np;
    vec3 l[SIM_CONTACT_PER_PAIR];
} sim_mf_cache;

/* One contact point of a body, gathered before its forces are applied (dynamics.c). */
typedef struct {
    vec3 p, n;    /* point and the normal that pushes the body out */
    double depth; /* m */
    vec3 vo;      /* velocity of the other side at p */
    double mu;
    int code;   /* the other side's participant code */
    int anchor; /* 1: a sticking anchor holds it (ground and supports) */
} sim_contact_pt;

/* The boxes of the crane parts at the current substep, with their motion (world.c fills
 * them, dynamics.c pushes bodies out of them). */
typedef struct {
    sim_obb box[SIM_MAX_CRANES][SIM_MAX_PARTS];
    vec3 v[SIM_MAX_CRANES][SIM_MAX_PARTS]; /* velocity of the box's centre */
    vec3 w[SIM_MAX_CRANES][SIM_MAX_PARTS]; /* angular velocity of its frame */
} sim_partset;

/* Obstacles near one body (dynamics.c): indices into scenario.obstacles. idx has room for
 * every obstacle of the scenario, so a list can never be cut short. */
typedef struct {
    int n;
    int *idx;
} sim_cand_list;

/* The rate the world samples the turbulence at (wind.c's sines are summed there and
 * interpolated in between): 15 times its highest frequency. */
#define WIND_TURB_KNOT_HZ 30.0

struct world {
    scenario def;
    world_state st;
    sim_event_list events;
    sim_grid grid;
    /* derived constants, computed at create */
    double inv_mass[SIM_MAX_BODIES];
    vec3 inertia[SIM_MAX_BODIES];
    int n_support[SIM_MAX_BODIES]; /* ropes whose bottom end is on this body */
    /* Scratch of the contact model, allocated by sim_dyn_init() so the step allocates
     * nothing: per body the obstacles near it, and one list for the ones within reach. */
    sim_cand_list cand[SIM_MAX_BODIES];
    sim_cand_list reach;
    /* Room for every contact point one body can have (ground, every obstacle, every crane
     * part, SIM_CONTACT_PER_PAIR each), so none is ever dropped; sized by sim_dyn_init(). */
    sim_contact_pt *cpts;
    int cpts_cap;
    /* Face contacts kept through a step (dynamics.c): per body, one per obstacle
     * (mf_obst[b * n_obstacles + i]), per part candidate and per other body. mf_epoch
     * counts the steps (world.c), so an entry never outlives the step that made it. */
    sim_mf_cache *mf_obst;
    sim_mf_cache mf_part[SIM_MAX_BODIES][SIM_MAX_CRANES * SIM_MAX_PARTS];
    sim_mf_cache mf_body[SIM_MAX_BODIES][SIM_MAX_BODIES];
    uint64_t mf_epoch;
    double mf_dt; /* the step's dt; negative: keep none (world_reset()'s zero substep) */
    /* Pairs of bodies hung on each other by a sling: they do not push each other. */
    unsigned char rigged[SIM_MAX_BODIES][SIM_MAX_BODIES];
    /* Sway damping of this step (sim_dyn_sway()): per rope the coefficient across it (N s/m),
     * per body the one on its velocity relative to its suspension (N s/m), and that
     * suspension: crane and tip, or -1. */
    double sway_rope[SIM_MAX_ROPES][2];
    double sway_body[SIM_MAX_BODIES][2];
    int sway_crane[SIM_MAX_BODIES], sway_tip[SIM_MAX_BODIES];
    /* Each coefficient comes in two, for the swing along the horizontal unit vector sway_e1
     * of the body's group and for the swing across it (a box's inertia differs along its
     * sides, and so do its frequencies); a rope takes its bottom body's directions. */
    vec3 sway_e1[SIM_MAX_BODIES];
    /* A load on a bridle (two or more taut legs from one top end, which make it a rigid
     * pendulum below their meeting point): the coefficient across the line from the meeting
     * point to its centre of mass (N s/m), which replaces its legs' sway_rope; a0 times its
     * inertia on its swing rate (sway_rot); and the body its legs hang from (-1: a crane tip,
     * -2: no bridle). sway_leg marks the legs. */
    double sway_bridle[SIM_MAX_BODIES][2];
    double sway_rot[SIM_MAX_BODIES][4]; /* 2 x 2, on the x and y swing rates (N m s) */
    int sway_bridle_top[SIM_MAX_BODIES];
    unsigned char sway_leg[SIM_MAX_ROPES];
    sim_partset parts;
    int parts_valid; /* parts.box matches the state's axes and time (world.c) */
    /* The tips at the end of the last step (its last substep's), which are the next step's
     * tips at its start: same axis values, same time. kin_valid is cleared wherever the
     * state is replaced or a step is undone (world.c). */
    sim_kin kin_end;
    int kin_valid;
    /* Per body, the crane parts its box (grown by the substep's margin) overlaps: c << 8 | p. */
    int n_pcand[SIM_MAX_BODIES];
    int pcand[SIM_MAX_BODIES][SIM_MAX_CRANES * SIM_MAX_PARTS];
    unsigned char part_needed[SIM_MAX_CRANES][SIM_MAX_PARTS]; /* a candidate of some body */
    vec3 part_c_prev[SIM_MAX_CRANES][SIM_MAX_PARTS];          /* box centres a substep before */
    int n_parts_total;
    /* Bodies that sleep through this step (sim_dyn_sleep(), at its start): at rest on the
     * ground or static supports, or hung from a crane that holds still, with nothing that
     * could reach them within the step, so they are neither integrated nor evaluated. A
     * function of the state and the step's levers, made afresh every step, so a restored
     * state sleeps the same bodies. */
    unsigned char asleep[SIM_MAX_BODIES];
    /* The bodies' poses at the last collision update (collision.c), so a sleeping load that
     * has not moved since and touched nothing then is not tested again; coll_valid is
     * cleared wherever the state is replaced (world.c). */
    vec3 coll_x[SIM_MAX_BODIES];
    quat coll_q[SIM_MAX_BODIES];
    int coll_valid;
    int n_bridles;      /* loads with sway_bridle_top >= -1 this step (sim_dyn_sway()) */
    int deck_obstacles; /* obstacles that move with the deck (sim_dyn_init()) */
    wind_turb turb;     /* the turbulence of st.wind (wind.c), remade when the wind changes */
    /* The turbulence at the knots k / WIND_TURB_KNOT_HZ and k + 1 around the time, which
     * the forces interpolate linearly: its 48 sines are summed once per knot, not once a
     * force evaluation (it holds nothing above 2 Hz). A function of the state and the time,
     * so results stay deterministic. */
    double turb_u0, turb_u1;
    int64_t turb_knot;
    int turb_ok;
};

/* The deck's motion at one time: its transform, the velocity v of the point at its moved
 * origin o and its angular velocity w, so a point p of the vessel moves at v + w x (p - o). */
typedef struct {
    xform x;
    vec3 v, w, o;
} sim_deck_motion;

/* kinematics.c: pure functions of the scenario, the axis values q and the time t. */
/* The moving deck's transform at time t (identity without a deck). */
xform sim_kin_deck(const scenario *s, double t);
/* The same with its velocities (all zero without a deck). */
void sim_kin_deck_motion(const scenario *s, double t, sim_deck_motion *m);
/* How far any point of obstacle o can get from where the scenario puts it as the deck moves,
 * along x, y and z (m): 0 for an obstacle that is not on the deck. Bounds of its box grow by
 * this. */
vec3 sim_kin_deck_reach(const scenario *s, const obstacle_def *o);
/* Transform of DH frame k of a crane (k = -1: base; past the chain, the last frame). */
xform sim_kin_frame(const scenario *s, int crane, const double *q, double t, int k);
/* All frames of a crane in one pass: out[0] is the base, out[k + 1] the frame after axis k
 * (SIM_MAX_AXES + 1 entries). Returns the number of DH axes. */
int sim_kin_frames(const scenario *s, int crane, const double *q, double t, xform *out);
vec3 sim_kin_tip(const scenario *s, int crane, const double *q, double t, int tip);
/* Operating radius: tip 0's distance from the z axis of the radius axis (or the base). */
double sim_kin_radius(const scenario *s, int crane, const double *q, double t);
/* The same from frames already computed by sim_kin_frames(). */
double sim_kin_radius_frames(const scenario *s, int crane, const xform *frames);
/* Damped least-squares step: dq (n_axes, zero for non-DH axes) that moves tip by dp. */
void sim_kin_ik_step(const scenario *s, int crane, const double *q, double t, int tip, vec3 dp,
                     double *dq);
/* Inverse kinematics from q0 (n_axes values): see world_crane_ik() in sim.h. */
int sim_kin_ik_solve(const scenario *s, int crane, const double *q0, double t, int tip, vec3 target,
                     double tol_m, double *q_out);

/* dynamics.c */
/* Allocates the contact scratch of a world whose def and grid are set; 0 or SIM_ENOMEM.
 * sim_dyn_deinit() frees it (and accepts a world whose init failed or never ran). */
int sim_dyn_init(world *w);
/* The contact of boxes a and b (sim_contact_box_box()), or the one c kept from earlier in
 * the step, its depths measured again; speed bounds how fast the boxes' points move against
 * each other (m/s), and a pair that can travel more than MF_SLIDE (dynamics.c) in
 * the step is not kept. */
int sim_dyn_box_box(world *w, sim_mf_cache *c, const sim_obb *a, const sim_obb *b, double speed,
                    sim_manifold *m);
/* Starts a step of dt: face contacts kept from before are dropped (see sim_dyn_box_box()); dt < 0
 * keeps none through the evaluations that follow. */
void sim_dyn_begin_step(world *w, double dt);
void sim_dyn_deinit(world *w);
/* The turbulent part of the wind speed at t (m/s) as the world applies it: wind.c's sum,
 * sampled at WIND_TURB_KNOT_HZ and interpolated linearly (cached in w). */
double sim_dyn_turbulence(world *w, double t);
void sim_dyn_substep(world *w, const sim_kin *k0, const sim_kin *k1, double h);
/* The lengths of the slings off the hook, which the substeps leave alone (they carry
 * nothing): measured at k, the tips of the step's end, with tension 0 and slack. */
void sim_dyn_slack_lengths(world *w, const sim_kin *k);
/* Marks the bodies that sleep through the coming step of dt (w->asleep) and brings them to
 * rest (v = w = 0); needs the step's part candidates (sim_dyn_part_candidates()) and, per
 * crane, whether it holds still through the step (still[c], world.c), which lets a hook
 * hung from it, and the load on the hook, sleep. Returns how many sleep. */
int sim_dyn_sleep(world *w, double dt, const unsigned char *still);
/* The obstacles each body that is awake can touch within the coming step of dt (w->cand),
 * in index order; after sim_dyn_sleep(). */
void sim_dyn_candidates(world *w, double dt);
int sim_dyn_substeps(world *w, const sim_kin *k, double dt);
void sim_dyn_prestretch(world *w, const sim_kin *k);
vec3 sim_dyn_rope_end_pos(const world *w, const sim_kin *k, const rope_end *e);
double sim_dyn_rope_keff(const world *w, int rope);
/* Kinetic + gravity + rope strain energy of the suspended bodies (J). */
double sim_dyn_energy(const world *w);

/* Rayleigh-Caughey sway damping coefficients for the coming step, from the rope tensions and
 * lengths of the state (see dynamics.c). */
void sim_dyn_sway(world *w, const sim_kin *k);
/* The crane parts each body may touch during the coming step of dt (w->pcand), from the
 * parts' boxes at its start; only those are moved with the substeps. */
void sim_dyn_part_candidates(world *w, double dt);

/* contact.c: contact manifolds. Each returns the number of points (0: apart), at most
 * SIM_CONTACT_PER_PAIR, and fills m (n from the first solid's partner towards it). */
int sim_contact_box_box(const sim_obb *a, const sim_obb *b, sim_manifold *m);
/* The edge contact of a's edges along ax[ia] and b's along ax[ib] alone (the axis
 * sim_contact_box_box() found in m->ref 3, m->ref_axis 3 ia + ib): one point, or 0 when the
 * boxes are apart along that axis or the edges are parallel. */
int sim_contact_box_box_edge(const sim_obb *a, int ia, const sim_obb *b, int ib, sim_manifold *m);
/* 1 when the boxes overlap: the same separating axes in a's frame (Gottschalk's test),
 * cheaper than sim_collision_overlap() for boxes that are close, dearer for far ones. */
int sim_contact_overlap(const sim_obb *a, const sim_obb *b);
int sim_contact_sphere_box(vec3 c, double r, const sim_obb *b, sim_manifold *m);
/* A box against the ground plane z = ground_z: its corners below it, n = +z. */
int sim_contact_box_ground(const sim_obb *a, double ground_z, sim_manifold *m);

/* grid.c: the broadphase of the obstacles (one on the deck listed over all it sweeps). */
int sim_grid_build(sim_grid *g, const scenario *s);
void sim_grid_free(sim_grid *g);
/* Calls fn(i, ctx) once per obstacle whose box may overlap [lo, hi]. */
void sim_grid_query(sim_grid *g, vec3 lo, vec3 hi, void (*fn)(int, void *), void *ctx);

/* collision.c */
/* The touching pairs at the current state and their collision / collision_end events;
 * frames[c].f as filled by sim_kin_frames() for every crane, and w->parts.box the parts'
 * boxes in them. */
void sim_collision_update(world *w, const sim_frameset *frames);
/* Separating-axis test of two oriented boxes: 1 when they overlap. */
int sim_collision_overlap(const sim_obb *a, const sim_obb *b);
/* The oriented box of crane part p of crane c, in the frames of sim_kin_frames(). */
sim_obb sim_collision_part_box(const scenario *s, int c, int p, const xform *frames);
/* The oriented box of an obstacle, and of a body at a position and orientation. */
sim_obb sim_collision_obstacle_box(const obstacle_def *o);
/* The same from the cosine and sine of its yaw (the grid keeps them). */
sim_obb sim_collision_obstacle_box_cs(const obstacle_def *o, double c, double s);
/* Obstacle i of a world whose grid is built, where the deck motion dm puts it (an on_deck
 * obstacle; the others, or dm NULL: where the scenario does). */
sim_obb sim_collision_obstacle_box_at(const world *w, int i, const sim_deck_motion *dm);
sim_obb sim_collision_body_box(const body_def *b, vec3 x, quat q);

/* chart.c: load charts and the load moment limiter (seed 004 eq. 3). */
/* Capacity (kg) of chart `chart` of crane cd at radius r, next-longer-radius rule. */
double sim_chart_capacity_at(const crane_def *cd, int chart, double radius_m);
/* The deceleration of a motion a cut-out stops, as a fraction of its drive's a_max. */
#define SIM_LMI_BRAKE 0.5
/* The LMI's radius, measured load and percentage at the start (world_reset()). */
void sim_chart_lmi_start(world *w);
/* The LMI after a step of dt: filtered load, percentage, warning and cut-out events. */
void sim_chart_lmi_step(world *w, const sim_frameset *frames, double dt);

/* events.c */
void sim_event_clear(sim_event_list *l);
/* Appends an event stamped with tick; past SIM_MAX_EVENTS it is counted in l->dropped. */
void sim_event_emit(sim_event_list *l, uint64_t tick, event_type t, const char *a, const char *b,
                    vec3 p, double value);

#endif
