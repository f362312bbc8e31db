/*
 * sim_local.h: internals shared by the files of common/. No other folder includes it.
 * Small inline vector, quaternion and transform helpers, and the world struct itself.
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

#endif

/* ------------------------------------------------------------------------------------------
 * The world (opaque outside common/).
 */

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

/* All DH frames of one crane (see sim_frames()). */
typedef struct {
    xform f[SIM_MAX_AXES + 1];
} sim_frameset;

/* Per-substep kinematic snapshot of the cranes: tip positions and velocities. */
typedef struct {
    vec3 tip[SIM_MAX_CRANES][SIM_MAX_TIPS];
    vec3 tipv[SIM_MAX_CRANES][SIM_MAX_TIPS];
    vec3 tipw[SIM_MAX_CRANES][SIM_MAX_TIPS]; /* angular velocity of the tip's frame */
} sim_kin;

struct world {
    scenario def;
    world_state st;
    sim_event events[SIM_MAX_EVENTS];
    int n_events;
    int events_dropped;
    sim_grid grid;
    /* derived constants, computed at create */
    double inv_mass[SIM_MAX_BODIES];
    vec3 inertia[SIM_MAX_BODIES];
    int n_support[SIM_MAX_BODIES];       /* ropes whose bottom end is on this body */
};

/* kinematics.c */
xform sim_deck_xform(const scenario *s, double t);
xform sim_frame(const scenario *s, int crane, const double *q, double t, int k);
/* All frames of a crane in one pass: out[0] is the base, out[k + 1] the frame after axis k
 * (SIM_MAX_AXES + 1 entries). Returns the number of DH axes. */
int sim_frames(const scenario *s, int crane, const double *q, double t, xform *out);
vec3 sim_tip(const scenario *s, int crane, const double *q, double t, int tip);
double sim_crane_radius(const scenario *s, int crane, const double *q, double t);
/* The same from frames already computed by sim_frames(). */
double sim_crane_radius_frames(const scenario *s, int crane, const xform *frames);
/* Damped least-squares step: dq (n_axes, zero for non-DH axes) that moves tip by dp. */
void sim_ik_step(const scenario *s, int crane, const double *q, double t, int tip, vec3 dp,
                 double *dq);

/* dynamics.c */
void sim_dyn_substep(world *w, const sim_kin *k0, const sim_kin *k1, double h);
int sim_dyn_substeps(world *w, const sim_kin *k, double dt);
void sim_dyn_prestretch(world *w, const sim_kin *k);
vec3 sim_rope_end_pos(const world *w, const sim_kin *k, const rope_end *e);
double sim_rope_keff(const world *w, int rope);
void sim_dyn_wind(const wind_def *wd, double t, vec3 *out);

/* collision.c */
int sim_grid_build(sim_grid *g, const scenario *s);
void sim_grid_free(sim_grid *g);
/* Calls fn(i, ctx) once per obstacle whose box may overlap [lo, hi]. */
void sim_grid_query(sim_grid *g, vec3 lo, vec3 hi, void (*fn)(int, void *), void *ctx);
/* frames[c].f as filled by sim_frames() for every crane at the current state. */
void sim_collide(world *w, const sim_frameset *frames);

/* world.c */
void sim_emit(world *w, event_type t, const char *a, const char *b, vec3 p, double value);
void sim_participant_name(const world *w, int code, char *buf, size_t n);
