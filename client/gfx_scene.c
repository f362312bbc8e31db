/*
 * gfx_scene.c: turns a scenario and an interpolated view into box instances. Everything but
 * the ground plane (which the renderer draws with its grid) is a box drawn from one
 * unit-cube mesh: obstacles (structures and supports in different colours), target pads,
 * every crane part in its DH frame, ropes and sling legs as thin boxes between their ends,
 * hook blocks, loads with their orientation, the plumb line and cross under each load, and
 * a stick figure at each signal vantage point showing the current hand signal, and a compass
 * rose on the ground (x east, y north). Pure, no GL,
 * and no allocation: the instance array is fixed.
 */
#include "gfx_local.h"

#include <math.h>
#include <string.h>

static gfx_inst *push(gfx_scene *sc)
{
    if (sc->n >= GFX_MAX_INST)
        return NULL;
    return &sc->inst[sc->n++];
}

static void box(gfx_scene *sc, const double *r9, vec3 c, vec3 h, float r, float g, float b, float a)
{
    gfx_inst *in = push(sc);
    if (!in)
        return;
    gfx_mat4 m = gfx_mat4_box(r9, c, h);
    memcpy(in->model, m.m, sizeof in->model);
    in->color[0] = r;
    in->color[1] = g;
    in->color[2] = b;
    in->color[3] = a;
}

/* The faces of the box (rotation r9, NULL: none; centre c, half sizes h) that look towards
 * the sun, as walls the suspended bodies' shadows fall on; with sides_only, its four sides
 * only (an obstacle's top is a receiver of every box's shadow already, gfx_recv). A face
 * that hardly faces the sun (grazing light) is left out. */
static void add_walls(gfx_scene *sc, const double *r9, vec3 c, vec3 h, int sides_only)
{
    static const double ident[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    const double *r = r9 ? r9 : ident;
    vec3 sun = gfx_sun_dir();
    double hs[3] = {h.x, h.y, h.z};
    for (int ax = 0; ax < 3; ax++) {
        vec3 a = v3(r[0 * 3 + ax], r[1 * 3 + ax], r[2 * 3 + ax]);
        if (sides_only && fabs(a.z) > 0.5)
            continue;
        for (int sgn = -1; sgn <= 1; sgn += 2) {
            vec3 n = gfx_v3scale(a, sgn);
            if (gfx_v3dot(n, sun) < 0.05 || sc->n_walls >= GFX_MAX_WALLS)
                continue;
            int b1 = (ax + 1) % 3, b2 = (ax + 2) % 3;
            gfx_wall *w = &sc->walls[sc->n_walls++];
            w->c = gfx_v3add(c, gfx_v3scale(n, hs[ax]));
            w->n = n;
            w->e1 = v3(r[0 * 3 + b1], r[1 * 3 + b1], r[2 * 3 + b1]);
            w->e2 = v3(r[0 * 3 + b2], r[1 * 3 + b2], r[2 * 3 + b2]);
            w->h1 = hs[b1];
            w->h2 = hs[b2];
        }
    }
}

static void yaw_r9(double yaw, double r[9])
{
    double c = cos(yaw), s = sin(yaw);
    double m[9] = {c, -s, 0, s, c, 0, 0, 0, 1};
    memcpy(r, m, sizeof m);
}

/* A box of square section `thick` from a to b. */
static void segment(gfx_scene *sc, vec3 a, vec3 b, double thick, float r, float g, float bl)
{
    vec3 d = gfx_v3sub(b, a);
    double len = gfx_v3len(d);
    if (len < 1e-6)
        return;
    vec3 ez = gfx_v3scale(d, 1.0 / len);
    vec3 helper = fabs(ez.z) < 0.9 ? v3(0, 0, 1) : v3(1, 0, 0);
    vec3 ex = gfx_v3norm(gfx_v3cross(helper, ez));
    vec3 ey = gfx_v3cross(ez, ex);
    double r9[9] = {ex.x, ey.x, ez.x, ex.y, ey.y, ez.y, ex.z, ey.z, ez.z};
    box(sc, r9, gfx_v3scale(gfx_v3add(a, b), 0.5), v3(thick * 0.5, thick * 0.5, len * 0.5), r, g,
        bl, 1.0f);
}

/* A rope or a plumb line: a segment the renderer keeps at least about a pixel wide however
 * far away it is (GFX_LINE_ALPHA), so that it stays one continuous line instead of breaking
 * into dashes where it is thinner than a pixel. */
static void line_segment(gfx_scene *sc, vec3 a, vec3 b, double thick, float r, float g, float bl)
{
    int n = sc->n;
    segment(sc, a, b, thick, r, g, bl);
    if (sc->n > n)
        sc->inst[n].color[3] = GFX_LINE_ALPHA;
}

/* A clear spot for the compass rose: 12-30 m from the site's centre, the first of 8
 * directions x 4 radii with nothing (obstacle, target, crane base, vantage point) within
 * 5 m. */
vec3 gfx_scene_compass(const scenario *s)
{
    vec3 c = v3(0, 0, 0);
    int n = 0;
    for (int i = 0; i < s->n_cranes; i++, n++)
        c = gfx_v3add(c, s->cranes[i].position);
    for (int i = 0; i < s->n_targets; i++, n++)
        c = gfx_v3add(c, s->targets[i].position);
    if (n)
        c = gfx_v3scale(c, 1.0 / n);
    for (int ri = 0; ri < 4; ri++)
        for (int k = 0; k < 8; k++) {
            double r = 12 + 6 * ri, a = (225 - 45 * k) * 3.14159265358979 / 180;
            vec3 p = v3(c.x + r * cos(a), c.y + r * sin(a), 0);
            int clear = 1;
            for (int o = 0; o < s->n_obstacles && clear; o++) {
                const obstacle_def *ob = &s->obstacles[o];
                double ext = fmax(ob->half.x, ob->half.y) + 5;
                clear = fabs(p.x - ob->center.x) > ext || fabs(p.y - ob->center.y) > ext;
            }
            for (int i = 0; i < s->n_targets && clear; i++)
                clear = hypot(p.x - s->targets[i].position.x, p.y - s->targets[i].position.y) > 5;
            for (int i = 0; i < s->n_cranes && clear; i++)
                clear = hypot(p.x - s->cranes[i].position.x, p.y - s->cranes[i].position.y) > 8;
            for (int i = 0; i < s->n_vantages && clear; i++)
                clear = hypot(p.x - s->vantages[i].position.x, p.y - s->vantages[i].position.y) > 3;
            if (clear)
                return p;
        }
    return v3(c.x - 12, c.y - 12, 0);
}

/* The compass rose on the ground: the world's one convention is x east, y north (z up), and
 * every heading turns counter-clockwise from east. North's arm is red and longer, with an
 * arrowhead; the others white. Flat (2 cm), so nothing trips over it. */
static void compass_rose(gfx_scene *sc, const scenario *s)
{
    vec3 p = gfx_scene_compass(s);
    double z = sc->ground_z + 0.02;
    double r9[9];
    yaw_r9(0, r9);
    box(sc, r9, v3(p.x, p.y + 1.75, z), v3(0.15, 1.75, 0.02), 0.85f, 0.12f, 0.10f, 1.0f); /* N */
    box(sc, r9, v3(p.x, p.y - 1.0, z), v3(0.12, 1.0, 0.02), 0.92f, 0.92f, 0.90f, 1.0f);  /* S */
    box(sc, r9, v3(p.x + 1.0, p.y, z), v3(1.0, 0.12, 0.02), 0.92f, 0.92f, 0.90f, 1.0f);  /* E */
    box(sc, r9, v3(p.x - 1.0, p.y, z), v3(1.0, 0.12, 0.02), 0.92f, 0.92f, 0.90f, 1.0f);  /* W */
    /* the arrowhead: two short bars at 45 degrees meeting at the north tip */
    for (int side = -1; side <= 1; side += 2) {
        double a = side * 0.785398;
        double rr[9];
        yaw_r9(a, rr);
        box(sc, rr, v3(p.x - side * 0.35, p.y + 3.15, z), v3(0.12, 0.5, 0.02), 0.85f, 0.12f, 0.10f,
            1.0f);
    }
    /* an "N" beyond the tip: two uprights and a diagonal */
    box(sc, r9, v3(p.x - 0.45, p.y + 4.6, z), v3(0.1, 0.6, 0.02), 0.85f, 0.12f, 0.10f, 1.0f);
    box(sc, r9, v3(p.x + 0.45, p.y + 4.6, z), v3(0.1, 0.6, 0.02), 0.85f, 0.12f, 0.10f, 1.0f);
    double rd[9];
    yaw_r9(0.64, rd);
    box(sc, rd, v3(p.x, p.y + 4.6, z), v3(0.1, 0.72, 0.02), 0.85f, 0.12f, 0.10f, 1.0f);
}

/* 1 for a target on the vessel's deck (`"on_deck": true` at sea): its position and yaw are
 * given with the deck level and it moves with the deck, as the simulation has it. */
static int target_moves(const scenario *s, const target_def *tg)
{
    return tg->on_deck && s->deck.enabled;
}

/* The half size of the box that lands on target tg (1 x 1 x 0.5 m without a load). */
static vec3 target_half(const scenario *s, const target_def *tg)
{
    return tg->load >= 0 && tg->load < s->n_bodies ? s->bodies[tg->load].half : v3(1, 1, 0.5);
}

#define PAD_MARGIN 0.15 /* the pad's green reaches this far past the load's footprint (m) */

/* The rotation of something turned by yaw about z and carried by the deck's transform dk
 * (NULL: on land, the yaw alone). */
static void deck_yaw_r9(const xform *dk, double yaw, double r9[9])
{
    double yr[9];
    yaw_r9(yaw, yr);
    if (!dk) {
        memcpy(r9, yr, sizeof yr);
        return;
    }
    for (int r = 0; r < 3; r++)
        for (int k = 0; k < 3; k++)
            r9[r * 3 + k] = dk->r[r * 3 + 0] * yr[0 * 3 + k] + dk->r[r * 3 + 1] * yr[1 * 3 + k] +
                            dk->r[r * 3 + 2] * yr[2 * 3 + k];
}

/* A point given in a target's frame at the deck level, where it is drawn: moved by dk (the
 * deck's transform at the frame's time) for a target on the deck, NULL: where it is given. */
static vec3 target_at(const xform *dk, vec3 p)
{
    return dk ? gfx_xapply(dk, p) : p;
}

/* The target's green pad, under where its load's box rests, turned by its yaw (and by the
 * deck's motion, dk; NULL for a fixed target). Returns the pad's centre as given. */
static vec3 target_pad(gfx_scene *sc, const scenario *s, const target_def *tg, const xform *dk)
{
    vec3 h = target_half(s, tg), c = tg->position;
    c.z = c.z - h.z + 0.012;
    double r9[9];
    deck_yaw_r9(dk, tg->yaw, r9);
    box(sc, r9, target_at(dk, c), v3(h.x + PAD_MARGIN, h.y + PAD_MARGIN, 0.012), GFX_COLOR_TARGET,
        1.0f);
    return c;
}

void gfx_scene_build(gfx_scene *sc, const scenario *s)
{
    sc->n = 0;
    sc->signal = -1;
    sc->signal_slowly = 0;
    sc->hide_vantage = -1;
    sc->show_target = -1;
    /* the ground is a plane the renderer draws with its grid; shadows fall on it. At sea
     * (a moving deck, the ground the sea bed below the surface) the plane is the water. */
    sc->ground = 1;
    sc->sea = s->deck.enabled && s->ground_z < GFX_SEA_Z;
    sc->ground_z = sc->sea ? GFX_SEA_Z : s->ground_z;
    sc->shadow_z = sc->ground_z;
    sc->n_recv = 0;
    sc->n_walls = 0;
    sc->cast_first = sc->cast_n = 0;
    for (int i = 0; i < s->n_obstacles; i++) {
        const obstacle_def *o = &s->obstacles[i];
        if (o->on_deck && s->deck.enabled)
            continue; /* part of the vessel: drawn moving with the deck (deck()) */
        double r9[9];
        yaw_r9(o->yaw, r9);
        if (o->kind == OBST_STRUCTURE)
            box(sc, r9, o->center, o->half, GFX_COLOR_STRUCTURE_OBST, 1.0f);
        else
            box(sc, r9, o->center, o->half, GFX_COLOR_SUPPORT_OBST, 1.0f);
        add_walls(sc, r9, o->center, o->half, 1);
        /* its top receives shadows when it stands clear of the ground and is more than a
         * post (a pole's top is a few pixels) */
        double top = o->center.z + o->half.z;
        if (sc->n_recv < GFX_MAX_RECV && top > sc->ground_z + 0.05 && o->half.x * o->half.y > 0.1) {
            gfx_recv *rv = &sc->recv[sc->n_recv++];
            *rv = (gfx_recv){.cx = o->center.x,
                             .cy = o->center.y,
                             .hx = o->half.x,
                             .hy = o->half.y,
                             .c = cos(o->yaw),
                             .s = sin(o->yaw),
                             .z = top};
        }
    }
    for (int i = 0; i < s->n_targets; i++) {
        const target_def *tg = &s->targets[i];
        if (target_moves(s, tg))
            continue; /* a place on the vessel: drawn moving with the deck (deck()) */
        vec3 c = target_pad(sc, s, tg, NULL), h = target_half(s, tg);
        if (sc->n_recv < GFX_MAX_RECV) { /* the green lies over its pad: it takes the shadow */
            gfx_recv *rv = &sc->recv[sc->n_recv++];
            *rv = (gfx_recv){.cx = c.x,
                             .cy = c.y,
                             .hx = h.x + PAD_MARGIN,
                             .hy = h.y + PAD_MARGIN,
                             .c = cos(tg->yaw),
                             .s = sin(tg->yaw),
                             .z = c.z + 0.012};
        }
    }
    compass_rose(sc, s);
    sc->n_static = sc->n;
    sc->n_static_walls = sc->n_walls;
}

vec3 gfx_sun_dir(void)
{
    return gfx_v3norm(v3(0.35, 0.25, 0.90));
}

vec3 gfx_shadow_point(vec3 p, double plane_z)
{
    vec3 sun = gfx_sun_dir();
    double h = p.z > plane_z ? p.z - plane_z : 0;
    return v3(p.x - sun.x * h / sun.z, p.y - sun.y * h / sun.z, plane_z);
}

int gfx_scene_surface_obstacle(const scenario *s, double x, double y, double below_z)
{
    double z = s->ground_z;
    int best = -1;
    for (int i = 0; i < s->n_obstacles; i++) {
        const obstacle_def *o = &s->obstacles[i];
        double c = cos(-o->yaw), sn = sin(-o->yaw);
        double lx = c * (x - o->center.x) - sn * (y - o->center.y);
        double ly = sn * (x - o->center.x) + c * (y - o->center.y);
        double top = o->center.z + o->half.z;
        if (fabs(lx) <= o->half.x && fabs(ly) <= o->half.y && top > z && top <= below_z + 1e-3) {
            z = top;
            best = i;
        }
    }
    return best;
}

double gfx_scene_surface_z(const scenario *s, double x, double y, double below_z)
{
    int o = gfx_scene_surface_obstacle(s, x, y, below_z);
    return o < 0 ? s->ground_z : s->obstacles[o].center.z + s->obstacles[o].half.z;
}

static vec3 rope_end_pos(const scenario *s, const proto_view *v, const rope_end *e, double t)
{
    if (e->kind == END_TIP) {
        if (e->a < 0 || e->a >= s->n_cranes)
            return v3(0, 0, 0);
        return cl_view_tip(s, v, e->a, e->b, t);
    }
    if (e->a < 0 || e->a >= v->n_bodies)
        return v3(0, 0, 0);
    /* A hook block's orientation is its own yaw, which the snapshot carries like a load's:
     * the rotator's servo lags its axis and stops at the drive's torque. */
    double r9[9];
    gfx_quat_to_r9(v->q_body[e->a], r9);
    xform f;
    memcpy(f.r, r9, sizeof f.r);
    f.p = v->x[e->a];
    return gfx_xapply(&f, e->point);
}

/* Arm poses of a hand signal in the figure's frame (x forward, y left, z up): upper arm and
 * forearm directions for the right arm [0..1] and the left arm [2..3]. */
static void signal_pose(int sig, int slowly, vec3 d[4])
{
    vec3 down_r = v3(0, -0.18, -1), down_l = v3(0, 0.18, -1);
    d[0] = d[1] = down_r;
    d[2] = d[3] = down_l;
    switch (sig) {
    case SIG_STOP:
        d[0] = d[1] = v3(0.6, -0.8, 0);
        break;
    case SIG_EMERGENCY_STOP:
        d[0] = d[1] = v3(0, -1, 0.05);
        d[2] = d[3] = v3(0, 1, 0.05);
        break;
    case SIG_HOIST:
        d[0] = v3(0, -1, 0);
        d[1] = v3(0, 0, 1);
        break;
    case SIG_LOWER:
        d[0] = d[1] = v3(0.35, -0.6, -0.7);
        break;
    case SIG_SWING_LEFT:
        d[2] = d[3] = v3(0, 1, 0.1);
        break;
    case SIG_SWING_RIGHT:
        d[0] = d[1] = v3(0, -1, 0.1);
        break;
    case SIG_RAISE_BOOM:
        d[0] = v3(0, -1, 0);
        d[1] = v3(0, -0.7, 0.7);
        break;
    case SIG_LOWER_BOOM:
        d[0] = v3(0, -1, 0);
        d[1] = v3(0, -0.7, -0.7);
        break;
    case SIG_RAISE_BOOM_LOWER_LOAD:
        d[0] = v3(0, -1, 0);
        d[1] = v3(0, -0.7, 0.7);
        d[2] = d[3] = v3(0.35, 0.6, -0.7);
        break;
    case SIG_LOWER_BOOM_RAISE_LOAD:
        d[0] = v3(0, -1, 0);
        d[1] = v3(0, -0.7, -0.7);
        d[2] = v3(0, 1, 0);
        d[3] = v3(0, 0, 1);
        break;
    case SIG_EXTEND_BOOM:
        d[0] = v3(0.7, -0.2, -0.6);
        d[1] = v3(0.3, -0.95, 0);
        d[2] = v3(0.7, 0.2, -0.6);
        d[3] = v3(0.3, 0.95, 0);
        break;
    case SIG_RETRACT_BOOM:
        d[0] = v3(0.7, -0.4, -0.6);
        d[1] = v3(0.3, 0.95, 0);
        d[2] = v3(0.7, 0.4, -0.6);
        d[3] = v3(0.3, -0.95, 0);
        break;
    case SIG_TROLLEY_IN:
        d[0] = v3(0.8, -0.3, -0.4);
        d[1] = v3(0.2, 0.95, 0.2);
        break;
    case SIG_TROLLEY_OUT:
        d[0] = v3(0.8, -0.3, -0.4);
        d[1] = v3(0.2, -0.95, 0.2);
        break;
    case SIG_TRAVEL:
        d[0] = v3(1, -0.1, 0.1);
        d[1] = v3(0.6, 0, 0.8);
        break;
    case SIG_DOG_EVERYTHING:
        d[0] = v3(0.5, -0.3, -0.8);
        d[1] = v3(0.4, 0.9, 0.1);
        d[2] = v3(0.5, 0.3, -0.8);
        d[3] = v3(0.4, -0.9, 0.1);
        break;
    case SIG_USE_MAIN_HOIST:
        d[0] = v3(0, -0.7, 0.7);
        d[1] = v3(0, 0.7, 0.7);
        break;
    case SIG_USE_WHIPLINE:
        d[0] = v3(0, -1, 0);
        d[1] = v3(0, 0, 1);
        d[2] = v3(0.3, 0.2, -0.9);
        d[3] = v3(0.3, -0.95, 0.2);
        break;
    default:
        break;
    }
    if (slowly && d[2].z < -0.9) { /* the free hand in front of the signalling one */
        d[2] = v3(0.7, 0.1, -0.3);
        d[3] = v3(0.4, -0.9, 0.2);
    }
}

static void figure(gfx_scene *sc, const vantage_def *vp, int sig, int slowly)
{
    vec3 look = gfx_v3sub(vp->look_at, vp->position);
    double yaw = atan2(look.y, look.x);
    double c = cos(yaw), s = sin(yaw);
    double r9[9] = {c, -s, 0, s, c, 0, 0, 0, 1};
    vec3 feet = v3(vp->position.x, vp->position.y, vp->position.z - GFX_FIGURE_EYE);
#define LOC(px, py, pz) v3(feet.x + c * (px)-s * (py), feet.y + s * (px) + c * (py), feet.z + (pz))
#define DIR(d) v3(c *(d).x - s * (d).y, s * (d).x + c * (d).y, (d).z)
    const float vest[3] = {0.70f, 0.95f, 0.10f};
    box(sc, r9, LOC(0, 0.1, 0.45), v3(0.08, 0.07, 0.45), 0.15f, 0.18f, 0.35f, 1.0f);
    box(sc, r9, LOC(0, -0.1, 0.45), v3(0.08, 0.07, 0.45), 0.15f, 0.18f, 0.35f, 1.0f);
    box(sc, r9, LOC(0, 0, 1.2), v3(0.12, 0.2, 0.3), vest[0], vest[1], vest[2], 1.0f);
    box(sc, r9, LOC(0, 0, 1.65), v3(0.11, 0.11, 0.13), 0.85f, 0.65f, 0.5f, 1.0f);
    box(sc, r9, LOC(0, 0, GFX_FIGURE_TOP - 0.05), v3(0.15, 0.15, 0.05), 0.95f, 0.95f, 0.95f,
        1.0f); /* hard hat */
    vec3 d[4];
    signal_pose(sig, slowly, d);
    for (int arm = 0; arm < 2; arm++) {
        vec3 sh = LOC(0, arm == 0 ? -0.24 : 0.24, 1.45);
        vec3 el = gfx_v3add(sh, gfx_v3scale(gfx_v3norm(DIR(d[2 * arm])), 0.32));
        vec3 ha = gfx_v3add(el, gfx_v3scale(gfx_v3norm(DIR(d[2 * arm + 1])), 0.32));
        segment(sc, sh, el, 0.09, vest[0], vest[1], vest[2]);
        segment(sc, el, ha, 0.08, vest[0], vest[1], vest[2]);
        box(sc, NULL, ha, v3(0.06, 0.06, 0.06), 0.85f, 0.65f, 0.5f, 1.0f);
    }
#undef LOC
#undef DIR
}

/* The vessel at time t: the scenario's on_deck obstacles and the pads of its on_deck targets
 * where the deck's motion puts them (sim_kin_deck_at(), the simulation's own transform); a scenario
 * at sea without them gets a box under the deck-mounted cranes, its top at their base, moving as
 * the deck does. That box's pose is the first deck-mounted crane's base frame (deck motion x
 * placement, common/kinematics.c) with the placement taken off again, so the drawing follows the
 * simulation's deck exactly. */
static void deck(gfx_scene *sc, const scenario *s, const proto_view *v, double t)
{
    /* A scenario that gives its vessel (on_deck obstacles) is drawn as the simulation has
     * it: those boxes where the deck's motion puts them, and no box of our own. */
    int given = 0;
    xform dk = sim_kin_deck_at(s, t);
    for (int i = 0; i < s->n_obstacles; i++) {
        const obstacle_def *o = &s->obstacles[i];
        if (!o->on_deck)
            continue;
        given = 1;
        double r9[9];
        deck_yaw_r9(&dk, o->yaw, r9);
        if (o->kind == OBST_STRUCTURE)
            box(sc, r9, gfx_xapply(&dk, o->center), o->half, GFX_COLOR_STRUCTURE_OBST, 1.0f);
        else
            box(sc, r9, gfx_xapply(&dk, o->center), o->half, GFX_COLOR_SUPPORT_OBST, 1.0f);
        add_walls(sc, r9, gfx_xapply(&dk, o->center), o->half, 1);
    }
    for (int i = 0; i < s->n_targets; i++)
        if (target_moves(s, &s->targets[i]))
            target_pad(sc, s, &s->targets[i], &dk);
    if (given || !sc->sea)
        return;
    int first = -1, n = 0;
    vec3 mid = v3(0, 0, 0);
    for (int i = 0; i < s->n_cranes && i < v->n_cranes; i++)
        if (s->cranes[i].on_deck) {
            if (first < 0)
                first = i;
            mid = gfx_v3add(mid, s->cranes[i].position);
            n++;
        }
    if (first < 0)
        return;
    mid = gfx_v3scale(mid, 1.0 / n);
    const crane_def *c = &s->cranes[first];
    /* base = D * P with P = (RotZ(yaw), position + RotZ(yaw) base_offset): D = base * P^-1 */
    xform base = sim_kin_frame_at(s, first, v->q[first], t, -1);
    double cy = cos(c->yaw), sy = sin(c->yaw);
    double pr[9] = {cy, -sy, 0, sy, cy, 0, 0, 0, 1};
    vec3 pp = v3(c->position.x + cy * c->base_offset.x - sy * c->base_offset.y,
                 c->position.y + sy * c->base_offset.x + cy * c->base_offset.y,
                 c->position.z + c->base_offset.z);
    double dr[9]; /* base.r * pr^T */
    for (int r = 0; r < 3; r++)
        for (int k = 0; k < 3; k++)
            dr[r * 3 + k] = base.r[r * 3 + 0] * pr[k * 3 + 0] + base.r[r * 3 + 1] * pr[k * 3 + 1] +
                            base.r[r * 3 + 2] * pr[k * 3 + 2];
    xform d;
    memcpy(d.r, dr, sizeof d.r);
    d.p = v3(0, 0, 0);
    vec3 rp = gfx_xapply(&d, pp);
    d.p = gfx_v3sub(base.p, rp);
    vec3 centre = v3(mid.x, mid.y, c->position.z - GFX_DECK_DEPTH * 0.5);
    box(sc, d.r, gfx_xapply(&d, centre), v3(GFX_DECK_HALF_X, GFX_DECK_HALF_Y, GFX_DECK_DEPTH * 0.5),
        GFX_COLOR_DECK, 1);
}

/* The target's tolerances on its pad: a ring of the position tolerance round its centre
 * and two lines at plus and minus the heading tolerance either side of its heading (both
 * ends: a symmetric load may lie either way round); on the deck's pad where the deck's
 * motion has it at time t. */
static void tolerance_marks(gfx_scene *sc, const scenario *s, const target_def *tg, double t)
{
    vec3 h = target_half(s, tg);
    xform dkt;
    const xform *dk = NULL;
    if (target_moves(s, tg)) {
        dkt = sim_kin_deck_at(s, t);
        dk = &dkt;
    }
    double z = tg->position.z - h.z + 0.04; /* just over the target pad */
    const float c[3] = {0.98f, 0.98f, 0.95f};
    double r = tg->pos_tol_m > 0 ? tg->pos_tol_m : 0.1;
    for (int k = 0; k < 24; k++) {
        double a0 = 2 * 3.14159265358979 * k / 24, a1 = 2 * 3.14159265358979 * (k + 1) / 24;
        segment(sc,
                target_at(dk, v3(tg->position.x + r * cos(a0), tg->position.y + r * sin(a0), z)),
                target_at(dk, v3(tg->position.x + r * cos(a1), tg->position.y + r * sin(a1), z)),
                0.04, c[0], c[1], c[2]);
    }
    double len = fmax(h.x, h.y) + 0.5;
    for (int side = -1; side <= 1; side += 2) {
        double a = tg->yaw + side * tg->yaw_tol_rad;
        vec3 d = v3(cos(a) * len, sin(a) * len, 0);
        segment(sc, target_at(dk, v3(tg->position.x - d.x, tg->position.y - d.y, z)),
                target_at(dk, v3(tg->position.x + d.x, tg->position.y + d.y, z)), 0.04, c[0], c[1],
                c[2]);
    }
}

void gfx_scene_update(gfx_scene *sc, const scenario *s, const proto_view *v, double t)
{
    sc->n = sc->n_static;
    sc->n_walls = sc->n_static_walls;
    if (s->deck.enabled)
        deck(sc, s, v, t);
    for (int ci = 0; ci < s->n_cranes && ci < v->n_cranes; ci++) {
        const crane_def *c = &s->cranes[ci];
        xform fr[SIM_MAX_AXES + 1];
        int have[SIM_MAX_AXES + 1] = {0};
        for (int i = 0; i < c->n_parts; i++) {
            const part_def *p = &c->parts[i];
            int k = p->frame < -1 ? -1 : p->frame >= c->n_axes ? c->n_axes - 1 : p->frame;
            if (!have[k + 1]) {
                fr[k + 1] = sim_kin_frame_at(s, ci, v->q[ci], t, k);
                have[k + 1] = 1;
            }
            const xform *f = &fr[k + 1];
            vec3 centre = gfx_xapply(f, p->center);
            add_walls(sc, f->r, centre, p->half, 0); /* the load's shadow falls on the crane */
            switch (p->kind) {
            case PART_COUNTERWEIGHT:
                box(sc, f->r, centre, p->half, 0.42f, 0.42f, 0.44f, 1);
                break;
            case PART_CAB:
                box(sc, f->r, centre, p->half, 0.80f, 0.86f, 0.92f, 1);
                break;
            case PART_TRACKS:
                box(sc, f->r, centre, p->half, 0.18f, 0.18f, 0.19f, 1);
                break;
            default:
                box(sc, f->r, centre, p->half, GFX_COLOR_CRANE, 1);
                break;
            }
        }
    }
    for (int i = 0; i < s->n_ropes; i++) {
        const rope_def *r = &s->ropes[i];
        vec3 a = rope_end_pos(s, v, &r->top, t), b = rope_end_pos(s, v, &r->bottom, t);
        int slack = i < v->n_ropes && v->tension_n[i] < 1.0;
        float g = slack ? 0.35f : 0.12f;
        line_segment(sc, a, b, r->kind == ROPE_HOIST ? 0.06 : 0.04, g, g, g);
    }
    /* the hook blocks and loads, one after the other: what casts shadows on the walls */
    sc->cast_first = sc->n;
    for (int i = 0; i < s->n_bodies && i < v->n_bodies; i++) {
        const body_def *b = &s->bodies[i];
        double r9[9];
        gfx_quat_to_r9(v->q_body[i], r9);
        if (b->kind == BODY_HOOK) {
            /* the block turned by its own yaw (the snapshot's), the hook hanging below it */
            double rad = b->half.x > 0 ? b->half.x : 0.3;
            box(sc, r9, v->x[i], v3(rad * 0.7, rad * 0.45, rad), 0.22f, 0.22f, 0.25f, 1);
            box(sc, r9, gfx_v3add(v->x[i], v3(0, 0, -rad * 1.15)),
                v3(rad * 0.2, rad * 0.2, rad * 0.25), 0.90f, 0.75f, 0.10f, 1);
        } else {
            box(sc, r9, v->x[i], b->half, GFX_COLOR_LOAD, 1);
        }
    }
    sc->cast_n = sc->n - sc->cast_first;
    for (int i = 0; i < s->n_bodies && i < v->n_bodies; i++) {
        const body_def *b = &s->bodies[i];
        if (b->kind == BODY_HOOK)
            continue;
        double r9[9];
        gfx_quat_to_r9(v->q_body[i], r9);
        /* landing point: plumb line from the load's underside to the surface, and a cross */
        double hz = fabs(r9[6]) * b->half.x + fabs(r9[7]) * b->half.y + fabs(r9[8]) * b->half.z;
        vec3 bottom = v3(v->x[i].x, v->x[i].y, v->x[i].z - hz);
        double zs = gfx_scene_surface_z(s, bottom.x, bottom.y, bottom.z);
        if (bottom.z - zs > 0.05)
            line_segment(sc, bottom, v3(bottom.x, bottom.y, zs), 0.03, GFX_COLOR_MARK);
        vec3 m = v3(bottom.x, bottom.y, zs + 0.015);
        box(sc, NULL, m, v3(1.2, 0.05, 0.015), GFX_COLOR_MARK, 1);
        box(sc, NULL, m, v3(0.05, 1.2, 0.015), GFX_COLOR_MARK, 1);
    }
    for (int i = 0; i < s->n_vantages; i++)
        if (strncmp(s->vantages[i].role, "signal", 6) == 0 && i != sc->hide_vantage)
            figure(sc, &s->vantages[i], sc->signal, sc->signal_slowly);
    if (sc->show_target >= 0 && sc->show_target < s->n_targets)
        tolerance_marks(sc, s, &s->targets[sc->show_target], t);
}
