/*
 * cl_format.c: what a client derives from a view (hook position, operating radius) and the
 * two text formats it shares with crane-sim, both formatted by common/: the CSV time
 * history (same stable columns, same extras, plus mono_s and view_tick; docs/client.md) and
 * the JSON-lines events (plus "seq"; docs/crane-sim.md lists the fields of every type).
 */
#include "client.h"

#include <math.h>
#include <string.h>

static vec3 xapply(const xform *x, vec3 p)
{
    return v3(x->r[0] * p.x + x->r[1] * p.y + x->r[2] * p.z + x->p.x,
              x->r[3] * p.x + x->r[4] * p.y + x->r[5] * p.z + x->p.y,
              x->r[6] * p.x + x->r[7] * p.y + x->r[8] * p.z + x->p.z);
}

vec3 cl_view_tip(const scenario *s, const proto_view *v, int crane, int tip, double t)
{
    const crane_def *c = &s->cranes[crane];
    if (tip < 0 || tip >= c->n_tips)
        return c->position;
    xform f = sim_kin_frame_at(s, crane, v->q[crane], t, c->tips[tip].frame);
    return xapply(&f, c->tips[tip].offset);
}

vec3 cl_view_hook(const scenario *s, const proto_view *v, int crane, double t)
{
    for (int r = 0; r < s->n_ropes; r++) {
        const rope_def *rd = &s->ropes[r];
        if (rd->kind != ROPE_HOIST || rd->crane != crane)
            continue;
        if (rd->bottom.kind == END_BODY && rd->bottom.a >= 0 && rd->bottom.a < s->n_bodies)
            return v->x[rd->bottom.a];
    }
    if (s->cranes[crane].n_tips > 0)
        return cl_view_tip(s, v, crane, 0, t);
    return s->cranes[crane].position;
}

double cl_view_radius(const scenario *s, const proto_view *v, int crane, double t)
{
    const crane_def *c = &s->cranes[crane];
    if (c->n_tips == 0)
        return 0;
    xform ax = sim_kin_frame_at(s, crane, v->q[crane], t, c->radius_axis);
    vec3 z = v3(ax.r[2], ax.r[5], ax.r[8]);
    vec3 tip = cl_view_tip(s, v, crane, 0, t);
    vec3 d = v3(tip.x - ax.p.x, tip.y - ax.p.y, tip.z - ax.p.z);
    double dz = d.x * z.x + d.y * z.y + d.z * z.z;
    vec3 radial = v3(d.x - z.x * dz, d.y - z.y * dz, d.z - z.z * dz);
    return sqrt(radial.x * radial.x + radial.y * radial.y + radial.z * radial.z);
}

/* The crane whose hoist rope holds body b (a hook block), or -1. */
static int crane_of_hook(const scenario *s, int b)
{
    for (int r = 0; r < s->n_ropes; r++)
        if (s->ropes[r].kind == ROPE_HOIST && s->ropes[r].bottom.kind == END_BODY &&
            s->ropes[r].bottom.a == b)
            return s->ropes[r].crane;
    return -1;
}

static vec3 end_at(const scenario *s, const proto_view *v, const rope_end *e)
{
    if (e->a < 0 || e->a >= s->n_bodies)
        return v3(0, 0, 0);
    vec3 p = sim_qrot(v->q_body[e->a], e->point);
    return v3(v->x[e->a].x + p.x, v->x[e->a].y + p.y, v->x[e->a].z + p.z);
}

int cl_view_share(const scenario *s, const proto_view *v, cl_share *out)
{
    for (int b = 0; b < s->n_bodies; b++) {
        if (s->bodies[b].kind != BODY_LOAD)
            continue;
        cl_share sh;
        memset(&sh, 0, sizeof sh);
        sh.load = b;
        int held[SIM_MAX_CRANES] = {0}, n_held = 0;
        for (int r = 0; r < s->n_ropes; r++) {
            const rope_def *rd = &s->ropes[r];
            if (rd->kind != ROPE_SLING || rd->bottom.kind != END_BODY || rd->bottom.a != b ||
                rd->top.kind != END_BODY)
                continue;
            int c = crane_of_hook(s, rd->top.a);
            if (c < 0 || c >= SIM_MAX_CRANES)
                continue;
            vec3 top = end_at(s, v, &rd->top), bot = end_at(s, v, &rd->bottom);
            vec3 d = v3(top.x - bot.x, top.y - bot.y, top.z - bot.z);
            double len = sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
            if (len > 0)
                sh.share_n[c] += v->tension_n[r] * d.z / len;
            n_held += !held[c];
            held[c] = 1;
        }
        if (n_held < 2)
            continue;
        double weight = s->bodies[b].mass_kg * s->gravity;
        for (int c = 0; c < SIM_MAX_CRANES; c++)
            sh.share_pct[c] = weight > 0 ? 100.0 * sh.share_n[c] / weight : 0;
        /* The longest axis of the box, in the world: its tilt is its angle to the
         * horizontal plane. */
        vec3 h = s->bodies[b].half;
        vec3 axis = h.x >= h.y && h.x >= h.z ? v3(1, 0, 0) : h.y >= h.z ? v3(0, 1, 0) : v3(0, 0, 1);
        vec3 w = sim_qrot(v->q_body[b], axis);
        sh.tilt_deg = fabs(asin(fmax(-1.0, fmin(1.0, w.z)))) * (180.0 / 3.14159265358979323846);
        *out = sh;
        return 0;
    }
    return -1;
}

/* The CSV lines come from common/history.c, shared with crane-sim; the client adds its
 * monotonic clock as a last column. 16 KiB holds the longest possible line. */
#define CL_LINE_MAX 16384

int cl_csv_header(FILE *f, const scenario *s)
{
    char line[CL_LINE_MAX];
    if (sim_history_header(line, sizeof line, s) < 0)
        return -1;
    fputs(line, f);
    fputs(",mono_s,view_tick\n", f);
    return ferror(f) ? -1 : 0;
}

int cl_csv_row(FILE *f, const scenario *s, const proto_view *v, double t, double mono_s)
{
    sim_history_row row;
    memset(&row, 0, sizeof row);
    row.t = t;
    for (int c = 0; c < s->n_cranes; c++) {
        row.radius_m[c] = cl_view_radius(s, v, c, t);
        row.capacity_pct[c] = v->capacity_pct[c];
        row.hook[c] = cl_view_hook(s, v, c, t);
        for (int a = 0; a < s->cranes[c].n_axes; a++)
            row.axis[c][a] = v->q[c][a];
    }
    for (int r = 0; r < s->n_ropes; r++)
        row.tension_n[r] = v->tension_n[r];
    for (int b = 0; b < s->n_bodies; b++) {
        row.x[b] = v->x[b];
        row.v[b] = v->v[b];
        row.q[b] = v->q_body[b];
    }
    char line[CL_LINE_MAX];
    if (sim_history_format(line, sizeof line, s, &row) < 0)
        return -1;
    fprintf(f, "%s,%.6f,%u\n", line, mono_s, (unsigned)v->tick);
    return ferror(f) ? -1 : 0;
}

/* The layout is common's (events_json.c), shared with crane-sim: docs/crane-sim.md,
 * "Events (JSON lines)". The client adds the session's sequence number. */
int cl_event_json(FILE *f, const msg_event *e, double dt)
{
    char line[SIM_EVENT_JSON_MAX];
    sim_event_line l = {.type = proto_event_name(e->type),
                        .seq = e->seq,
                        .tick = e->tick,
                        .t = (double)e->tick * dt,
                        .a = e->a,
                        .b = e->b,
                        .point = e->point,
                        .value = e->value};
    if (sim_event_json(line, sizeof line, &l) < 0)
        return -1;
    fputs(line, f);
    fputc('\n', f);
    return ferror(f) ? -1 : 0;
}
