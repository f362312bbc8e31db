/*
 * cl_format.c: what a client derives from a view (hook position, operating radius) and the
 * two text formats it shares with crane-sim, both formatted by common/: the CSV time
 * history (same stable columns, same extras, plus mono_s; docs/client.md) and the JSON-lines
 * events (plus "seq"; docs/crane-sim.md lists the fields of every type).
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

/* The CSV lines come from common/history.c, shared with crane-sim; the client adds its
 * monotonic clock as a last column. 16 KiB holds the longest possible line. */
#define CL_LINE_MAX 16384

int cl_csv_header(FILE *f, const scenario *s)
{
    char line[CL_LINE_MAX];
    if (sim_history_header(line, sizeof line, s) < 0)
        return -1;
    fputs(line, f);
    fputs(",mono_s\n", f);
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
    fprintf(f, "%s,%.6f\n", line, mono_s);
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
