/*
 * collision.c: which parts touch. A uniform grid over the site holds the static obstacles
 * (so a thousand of them cost a few cell look-ups per moving part), oriented boxes are
 * tested with the separating-axis theorem, and the set of touching pairs is kept in the
 * world state so that the first touch gives one `collision` event and the end of contact
 * one `collision_end`. Loads may rest on the ground and on supports (truck bed, cribbing,
 * target pads) without an event; everything else that touches is a collision.
 */
#include "sim_local.h"

#include <stdlib.h>

/* Participant codes: kind in the top byte, then crane and index. */
enum { P_GROUND = 1, P_OBST = 2, P_BODY = 3, P_PART = 4 };
#define PCODE(kind, a, b) (((kind) << 24) | ((a) << 16) | (b))
#define PKIND(c) (((c) >> 24) & 0xff)
#define PA(c) (((c) >> 16) & 0xff)
#define PB(c) ((c)&0xffff)

typedef struct {
    vec3 c;
    vec3 ax[3];
    vec3 h;
} obb;

static void obstacle_aabb(const obstacle_def *o, vec3 *lo, vec3 *hi)
{
    double c = fabs(cos(o->yaw)), s = fabs(sin(o->yaw));
    double ex = c * o->half.x + s * o->half.y, ey = s * o->half.x + c * o->half.y;
    *lo = v3(o->center.x - ex, o->center.y - ey, o->center.z - o->half.z);
    *hi = v3(o->center.x + ex, o->center.y + ey, o->center.z + o->half.z);
}

int sim_grid_build(sim_grid *g, const scenario *s)
{
    memset(g, 0, sizeof *g);
    int n = s->n_obstacles;
    g->cell = 8.0;
    g->n_obst = n;
    if (n == 0)
        return 0;
    vec3 lo = v3(INFINITY, INFINITY, 0), hi = v3(-INFINITY, -INFINITY, 0);
    for (int i = 0; i < n; i++) {
        vec3 a, b;
        obstacle_aabb(&s->obstacles[i], &a, &b);
        lo.x = fmin(lo.x, a.x);
        lo.y = fmin(lo.y, a.y);
        hi.x = fmax(hi.x, b.x);
        hi.y = fmax(hi.y, b.y);
    }
    g->x0 = lo.x;
    g->y0 = lo.y;
    g->nx = (int)((hi.x - lo.x) / g->cell) + 1;
    g->ny = (int)((hi.y - lo.y) / g->cell) + 1;
    /* Keep the grid bounded however large the site: grow the cell instead. */
    while ((long)g->nx * g->ny > 65536) {
        g->cell *= 2;
        g->nx = (int)((hi.x - lo.x) / g->cell) + 1;
        g->ny = (int)((hi.y - lo.y) / g->cell) + 1;
    }
    int cells = g->nx * g->ny;
    g->start = calloc((size_t)cells + 1, sizeof(int));
    g->stamp = calloc((size_t)n, sizeof(unsigned));
    g->cs = malloc(sizeof(double) * 2 * (size_t)n);
    g->lo = malloc(sizeof(vec3) * (size_t)n);
    g->hi = malloc(sizeof(vec3) * (size_t)n);
    if (!g->start || !g->stamp || !g->cs || !g->lo || !g->hi)
        goto fail;
    for (int i = 0; i < n; i++) {
        g->cs[2 * i] = cos(s->obstacles[i].yaw);
        g->cs[2 * i + 1] = sin(s->obstacles[i].yaw);
        obstacle_aabb(&s->obstacles[i], &g->lo[i], &g->hi[i]);
    }
    /* Two passes: count, then fill. */
    for (int pass = 0; pass < 2; pass++) {
        int *cursor = NULL;
        if (pass == 1) {
            for (int c = 0; c < cells; c++)
                g->start[c + 1] += g->start[c];
            g->n_items = g->start[cells];
            g->items = malloc(sizeof(int) * (size_t)(g->n_items > 0 ? g->n_items : 1));
            cursor = calloc((size_t)cells, sizeof(int));
            if (!g->items || !cursor) {
                free(cursor);
                goto fail;
            }
        }
        for (int i = 0; i < n; i++) {
            vec3 a, b;
            obstacle_aabb(&s->obstacles[i], &a, &b);
            int x0 = (int)((a.x - g->x0) / g->cell), x1 = (int)((b.x - g->x0) / g->cell);
            int y0 = (int)((a.y - g->y0) / g->cell), y1 = (int)((b.y - g->y0) / g->cell);
            for (int y = y0; y <= y1 && y < g->ny; y++)
                for (int x = x0; x <= x1 && x < g->nx; x++) {
                    int c = y * g->nx + x;
                    if (pass == 0)
                        g->start[c + 1]++;
                    else
                        g->items[g->start[c] + cursor[c]++] = i;
                }
        }
        free(cursor);
    }
    return 0;
fail:
    sim_grid_free(g);
    return SIM_ENOMEM;
}

void sim_grid_free(sim_grid *g)
{
    free(g->start);
    free(g->items);
    free(g->stamp);
    free(g->cs);
    free(g->lo);
    free(g->hi);
    memset(g, 0, sizeof *g);
}

void sim_grid_query(sim_grid *g, vec3 lo, vec3 hi, void (*fn)(int, void *), void *ctx)
{
    if (!g->start)
        return;
    if (g->n_obst <= 16) {
        /* A handful of obstacles: a straight scan of their boxes is cheaper than cells. */
        for (int i = 0; i < g->n_obst; i++)
            if (!(g->lo[i].x > hi.x || g->hi[i].x < lo.x || g->lo[i].y > hi.y ||
                  g->hi[i].y < lo.y || g->lo[i].z > hi.z || g->hi[i].z < lo.z))
                fn(i, ctx);
        return;
    }
    double fx0 = floor((lo.x - g->x0) / g->cell), fx1 = floor((hi.x - g->x0) / g->cell);
    double fy0 = floor((lo.y - g->y0) / g->cell), fy1 = floor((hi.y - g->y0) / g->cell);
    if (!(fx1 >= 0 && fy1 >= 0 && fx0 < g->nx && fy0 < g->ny))
        return;
    int x0 = fx0 < 0 ? 0 : (int)fx0, y0 = fy0 < 0 ? 0 : (int)fy0;
    int x1 = fx1 >= g->nx ? g->nx - 1 : (int)fx1, y1 = fy1 >= g->ny ? g->ny - 1 : (int)fy1;
    if (++g->stamp_now == 0) {
        memset(g->stamp, 0, sizeof(unsigned) * (size_t)g->n_obst);
        g->stamp_now = 1;
    }
    for (int y = y0; y <= y1; y++)
        for (int x = x0; x <= x1; x++) {
            int c = y * g->nx + x;
            for (int k = g->start[c]; k < g->start[c + 1]; k++) {
                int i = g->items[k];
                if (g->stamp[i] == g->stamp_now)
                    continue;
                g->stamp[i] = g->stamp_now;
                if (g->lo[i].x > hi.x || g->hi[i].x < lo.x || g->lo[i].y > hi.y ||
                    g->hi[i].y < lo.y || g->lo[i].z > hi.z || g->hi[i].z < lo.z)
                    continue;
                fn(i, ctx);
            }
        }
}

static obb obb_of_obstacle(const sim_grid *g, const obstacle_def *o, int i)
{
    obb b;
    double c = g->cs[2 * i], s = g->cs[2 * i + 1];
    b.c = o->center;
    b.ax[0] = v3(c, s, 0);
    b.ax[1] = v3(-s, c, 0);
    b.ax[2] = v3(0, 0, 1);
    b.h = o->half;
    return b;
}

static obb obb_of_body(const world *w, int i)
{
    const body_def *bd = &w->def.bodies[i];
    const body_state *bs = &w->st.body[i];
    obb b;
    b.c = bs->x;
    if (bd->kind == BODY_HOOK) {
        b.ax[0] = v3(1, 0, 0);
        b.ax[1] = v3(0, 1, 0);
        b.ax[2] = v3(0, 0, 1);
        b.h = v3(bd->half.x, bd->half.x, bd->half.x);
    } else {
        b.ax[0] = qrot(bs->q, v3(1, 0, 0));
        b.ax[1] = qrot(bs->q, v3(0, 1, 0));
        b.ax[2] = qrot(bs->q, v3(0, 0, 1));
        b.h = bd->half;
    }
    return b;
}

static obb obb_of_part(const world *w, int c, int p, const xform *frames)
{
    const part_def *pd = &w->def.cranes[c].parts[p];
    const xform *f = &frames[pd->frame + 1];
    obb b;
    b.c = xapply(f, pd->center);
    for (int k = 0; k < 3; k++)
        b.ax[k] = xaxis(f, k);
    b.h = pd->half;
    return b;
}

static double obb_radius(const obb *b, vec3 axis)
{
    return b->h.x * fabs(v3dot(b->ax[0], axis)) + b->h.y * fabs(v3dot(b->ax[1], axis)) +
           b->h.z * fabs(v3dot(b->ax[2], axis));
}

/* Separating-axis test over the 15 candidate axes, after a bounding-sphere rejection. */
static int obb_overlap(const obb *a, const obb *b)
{
    vec3 d = v3sub(b->c, a->c);
    double ra = v3len(a->h), rb = v3len(b->h);
    if (v3dot(d, d) > (ra + rb) * (ra + rb))
        return 0;
    vec3 axes[15];
    int n = 0;
    for (int i = 0; i < 3; i++) {
        axes[n++] = a->ax[i];
        axes[n++] = b->ax[i];
    }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            vec3 x = v3cross(a->ax[i], b->ax[j]);
            if (v3dot(x, x) > 1e-12)
                axes[n++] = v3norm(x);
        }
    for (int i = 0; i < n; i++) {
        double dist = fabs(v3dot(d, axes[i]));
        if (dist > obb_radius(a, axes[i]) + obb_radius(b, axes[i]))
            return 0;
    }
    return 1;
}

static vec3 obb_closest(const obb *b, vec3 p)
{
    vec3 d = v3sub(p, b->c), r = b->c;
    double h[3] = {b->h.x, b->h.y, b->h.z};
    for (int k = 0; k < 3; k++) {
        double t = v3dot(d, b->ax[k]);
        t = fmax(-h[k], fmin(h[k], t));
        r = v3madd(r, b->ax[k], t);
    }
    return r;
}

static vec3 obb_aabb_half(const obb *b)
{
    vec3 ex =
        v3(obb_radius(b, v3(1, 0, 0)), obb_radius(b, v3(0, 1, 0)), obb_radius(b, v3(0, 0, 1)));
    return ex;
}

void sim_participant_name(const world *w, int code, char *buf, size_t n)
{
    switch (PKIND(code)) {
    case P_GROUND:
        sim_strlcpy(buf, "ground", n);
        break;
    case P_OBST:
        sim_strlcpy(buf, w->def.obstacles[PB(code)].id, n);
        break;
    case P_BODY:
        sim_strlcpy(buf, w->def.bodies[PB(code)].id, n);
        break;
    case P_PART: {
        const crane_def *c = &w->def.cranes[PA(code)];
        char tmp[2 * SIM_ID_LEN + 2];
        size_t lc = strlen(c->id), lp = strlen(c->parts[PB(code)].id);
        memcpy(tmp, c->id, lc);
        tmp[lc] = '/';
        memcpy(tmp + lc + 1, c->parts[PB(code)].id, lp + 1);
        sim_strlcpy(buf, tmp, n);
        break;
    }
    default:
        sim_strlcpy(buf, "?", n);
    }
}

typedef struct {
    int a[SIM_MAX_PAIRS * 2], b[SIM_MAX_PAIRS * 2];
    vec3 p[SIM_MAX_PAIRS * 2];
    double speed[SIM_MAX_PAIRS * 2];
    int n;
} pair_set;

static void pair_add(pair_set *ps, int a, int b, vec3 p, double speed)
{
    if (a > b) {
        int t = a;
        a = b;
        b = t;
    }
    for (int i = 0; i < ps->n; i++)
        if (ps->a[i] == a && ps->b[i] == b)
            return;
    if (ps->n >= SIM_MAX_PAIRS * 2)
        return;
    ps->a[ps->n] = a;
    ps->b[ps->n] = b;
    ps->p[ps->n] = p;
    ps->speed[ps->n] = speed;
    ps->n++;
}

typedef struct {
    const world *w;
    obb box;
    int code;
    vec3 vel;
    int structures_only;
    pair_set *ps;
} obst_query;

static void obst_visit(int i, void *ctx)
{
    obst_query *q = ctx;
    const obstacle_def *o = &q->w->def.obstacles[i];
    if (q->structures_only && o->kind != OBST_STRUCTURE)
        return;
    obb ob = obb_of_obstacle(&q->w->grid, o, i);
    if (!obb_overlap(&q->box, &ob))
        return;
    vec3 p1 = obb_closest(&ob, q->box.c);
    vec3 p = v3scale(v3add(p1, obb_closest(&q->box, p1)), 0.5);
    pair_add(q->ps, q->code, PCODE(P_OBST, 0, i), p, v3len(q->vel));
}

static void query_obstacles(world *w, const obb *b, int code, vec3 vel, int structures_only,
                            pair_set *ps)
{
    obst_query q = {w, *b, code, vel, structures_only, ps};
    vec3 e = obb_aabb_half(b);
    sim_grid_query(&w->grid, v3sub(b->c, e), v3add(b->c, e), obst_visit, &q);
}

/* Is load body `load` hung (through slings) from hook body `hook`? Then they may touch. */
static int rigged_together(const world *w, int x, int y)
{
    for (int r = 0; r < w->def.n_ropes; r++) {
        const rope_def *rd = &w->def.ropes[r];
        if (rd->top.kind == END_BODY && rd->bottom.kind == END_BODY &&
            ((rd->top.a == x && rd->bottom.a == y) || (rd->top.a == y && rd->bottom.a == x)))
            return 1;
    }
    return 0;
}

void sim_collide(world *w, const sim_kin *k)
{
    (void)k;
    const scenario *s = &w->def;
    world_state *st = &w->st;
    pair_set ps;
    ps.n = 0;
    obb parts[SIM_MAX_CRANES][SIM_MAX_PARTS];
    vec3 partv[SIM_MAX_CRANES][SIM_MAX_PARTS];
    for (int c = 0; c < s->n_cranes; c++) {
        xform f[SIM_MAX_AXES + 1];
        sim_frames(s, c, st->crane[c].q, st->t, f);
        for (int p = 0; p < s->cranes[c].n_parts; p++)
            parts[c][p] = obb_of_part(w, c, p, f);
        /* Part velocities (for impact speeds) only matter on a touch; estimate them from the
         * axis rates: a backward difference over the step. */
        int moving = 0;
        for (int a = 0; a < s->cranes[c].n_axes; a++)
            moving |= st->crane[c].qd[a] != 0;
        moving |= s->cranes[c].on_deck && s->deck.enabled;
        if (moving) {
            double qprev[SIM_MAX_AXES];
            for (int a = 0; a < SIM_MAX_AXES; a++)
                qprev[a] = st->crane[c].q[a] - st->crane[c].qd[a] * s->dt;
            xform fp[SIM_MAX_AXES + 1];
            sim_frames(s, c, qprev, st->t - s->dt, fp);
            for (int p = 0; p < s->cranes[c].n_parts; p++) {
                obb prev = obb_of_part(w, c, p, fp);
                partv[c][p] = v3scale(v3sub(parts[c][p].c, prev.c), 1.0 / s->dt);
            }
        } else {
            for (int p = 0; p < s->cranes[c].n_parts; p++)
                partv[c][p] = v3(0, 0, 0);
        }
    }
    for (int i = 0; i < s->n_bodies; i++) {
        obb bi = obb_of_body(w, i);
        int code = PCODE(P_BODY, 0, i);
        vec3 vel = st->body[i].v;
        int hook = s->bodies[i].kind == BODY_HOOK;
        /* A load may rest on supports; a hook block touching anything is a collision. */
        query_obstacles(w, &bi, code, vel, !hook, &ps);
        if (hook && bi.c.z - bi.h.z <= s->ground_z)
            pair_add(&ps, code, PCODE(P_GROUND, 0, 0), v3(bi.c.x, bi.c.y, s->ground_z), v3len(vel));
        for (int c = 0; c < s->n_cranes; c++)
            for (int p = 0; p < s->cranes[c].n_parts; p++)
                if (obb_overlap(&bi, &parts[c][p])) {
                    vec3 pc = obb_closest(&parts[c][p], bi.c);
                    pair_add(&ps, code, PCODE(P_PART, c, p), pc, v3len(v3sub(vel, partv[c][p])));
                }
        for (int j = i + 1; j < s->n_bodies; j++) {
            if (rigged_together(w, i, j))
                continue;
            obb bj = obb_of_body(w, j);
            if (obb_overlap(&bi, &bj)) {
                vec3 pc = obb_closest(&bj, bi.c);
                pair_add(&ps, code, PCODE(P_BODY, 0, j), pc, v3len(v3sub(vel, st->body[j].v)));
            }
        }
    }
    for (int c = 0; c < s->n_cranes; c++)
        for (int p = 0; p < s->cranes[c].n_parts; p++) {
            if (s->cranes[c].parts[p].kind == PART_TRACKS)
                continue;
            query_obstacles(w, &parts[c][p], PCODE(P_PART, c, p), partv[c][p], 1, &ps);
            for (int c2 = c + 1; c2 < s->n_cranes; c2++)
                for (int p2 = 0; p2 < s->cranes[c2].n_parts; p2++)
                    if (obb_overlap(&parts[c][p], &parts[c2][p2]))
                        pair_add(&ps, PCODE(P_PART, c, p), PCODE(P_PART, c2, p2),
                                 obb_closest(&parts[c2][p2], parts[c][p].c),
                                 v3len(v3sub(partv[c][p], partv[c2][p2])));
        }
    /* New pairs start a collision; pairs no longer touching end one. */
    char na[2 * SIM_ID_LEN + 2], nb[2 * SIM_ID_LEN + 2];
    for (int i = 0; i < st->n_pairs; i++) {
        int found = 0;
        for (int j = 0; j < ps.n && !found; j++)
            found = ps.a[j] == st->pairs[i].a && ps.b[j] == st->pairs[i].b;
        if (!found) {
            sim_participant_name(w, st->pairs[i].a, na, sizeof na);
            sim_participant_name(w, st->pairs[i].b, nb, sizeof nb);
            sim_emit(w, EV_COLLISION_END, na, nb, v3(0, 0, 0), 0);
        }
    }
    for (int j = 0; j < ps.n; j++) {
        int found = 0;
        for (int i = 0; i < st->n_pairs && !found; i++)
            found = ps.a[j] == st->pairs[i].a && ps.b[j] == st->pairs[i].b;
        if (!found) {
            sim_participant_name(w, ps.a[j], na, sizeof na);
            sim_participant_name(w, ps.b[j], nb, sizeof nb);
            sim_emit(w, EV_COLLISION, na, nb, ps.p[j], ps.speed[j]);
        }
    }
    st->n_pairs = ps.n < SIM_MAX_PAIRS ? ps.n : SIM_MAX_PAIRS;
    for (int j = 0; j < st->n_pairs; j++) {
        st->pairs[j].a = ps.a[j];
        st->pairs[j].b = ps.b[j];
    }
}
