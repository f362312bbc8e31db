/*
 * history.c: the time-history CSV shared by crane-sim and the headless client (seed 000
 * keeps a crane's motion as time-history files). The columns DESIGN.md names come first
 * and stay stable; extras follow, so positional readers keep working. Formatting only, into
 * the caller's buffer: no I/O here. The JSON string and number formatting of the event lines
 * lives here too, for the same two writers.
 */
#include "sim_local.h"

#include <stdarg.h>
#include <stdio.h>

typedef struct {
    char *buf;
    size_t cap, len;
    int overflow;
} textbuf;

static void tb_printf(textbuf *tb, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static void tb_printf(textbuf *tb, const char *fmt, ...)
{
    if (tb->overflow)
        return;
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(tb->buf + tb->len, tb->cap - tb->len, fmt, ap);
    va_end(ap);
    if (n < 0 || (size_t)n >= tb->cap - tb->len)
        tb->overflow = 1;
    else
        tb->len += (size_t)n;
}

/* A header cell: ids are scenario text, so quote them if they contain CSV syntax. */
static void tb_name(textbuf *tb, const char *id, const char *suffix)
{
    if (!strpbrk(id, ",\"\r\n")) {
        tb_printf(tb, ",%s.%s", id, suffix);
        return;
    }
    tb_printf(tb, ",\"");
    for (const char *p = id; *p; p++)
        tb_printf(tb, *p == '"' ? "\"\"" : "%c", *p);
    tb_printf(tb, ".%s\"", suffix);
}

static int tb_done(textbuf *tb)
{
    if (tb->cap > 0)
        tb->buf[tb->overflow ? 0 : tb->len] = '\0';
    return tb->overflow ? -1 : (int)tb->len;
}

int sim_history_header(char *buf, size_t cap, const scenario *s)
{
    static const char *const crane_cols[] = {"radius_m", "capacity_pct", "hook_x", "hook_y",
                                             "hook_z"};
    static const char *const xyz[] = {"x", "y", "z"};
    static const char *const load_extra[] = {"vx", "vy", "vz", "yaw_deg"};
    textbuf tb = {buf, cap, 0, cap == 0};
    tb_printf(&tb, "t");
    for (int c = 0; c < s->n_cranes; c++)
        for (size_t k = 0; k < 5; k++)
            tb_name(&tb, s->cranes[c].id, crane_cols[k]);
    for (int r = 0; r < s->n_ropes; r++)
        tb_name(&tb, s->ropes[r].id, "tension_n");
    for (int b = 0; b < s->n_bodies; b++)
        if (s->bodies[b].kind == BODY_LOAD)
            for (size_t k = 0; k < 3; k++)
                tb_name(&tb, s->bodies[b].id, xyz[k]);
    for (int c = 0; c < s->n_cranes; c++)
        for (int a = 0; a < s->cranes[c].n_axes; a++)
            tb_name(&tb, s->cranes[c].id, s->cranes[c].axes[a].id);
    for (int b = 0; b < s->n_bodies; b++)
        if (s->bodies[b].kind == BODY_LOAD)
            for (size_t k = 0; k < 4; k++)
                tb_name(&tb, s->bodies[b].id, load_extra[k]);
    for (int b = 0; b < s->n_bodies; b++)
        if (s->bodies[b].kind == BODY_HOOK)
            for (size_t k = 0; k < 3; k++)
                tb_name(&tb, s->bodies[b].id, xyz[k]);
    return tb_done(&tb);
}

int sim_history_format(char *buf, size_t cap, const scenario *s, const sim_history_row *r)
{
    textbuf tb = {buf, cap, 0, cap == 0};
    tb_printf(&tb, "%.6f", r->t);
    for (int c = 0; c < s->n_cranes; c++)
        tb_printf(&tb, ",%.9g,%.9g,%.9g,%.9g,%.9g", r->radius_m[c], r->capacity_pct[c],
                  r->hook[c].x, r->hook[c].y, r->hook[c].z);
    for (int i = 0; i < s->n_ropes; i++)
        tb_printf(&tb, ",%.9g", r->tension_n[i]);
    for (int b = 0; b < s->n_bodies; b++)
        if (s->bodies[b].kind == BODY_LOAD)
            tb_printf(&tb, ",%.9g,%.9g,%.9g", r->x[b].x, r->x[b].y, r->x[b].z);
    for (int c = 0; c < s->n_cranes; c++)
        for (int a = 0; a < s->cranes[c].n_axes; a++)
            tb_printf(&tb, ",%.9g", r->axis[c][a]);
    for (int b = 0; b < s->n_bodies; b++)
        if (s->bodies[b].kind == BODY_LOAD)
            tb_printf(&tb, ",%.9g,%.9g,%.9g,%.9g", r->v[b].x, r->v[b].y, r->v[b].z,
                      qheading(r->q[b]) * (180.0 / M_PI));
    for (int b = 0; b < s->n_bodies; b++)
        if (s->bodies[b].kind == BODY_HOOK)
            tb_printf(&tb, ",%.9g,%.9g,%.9g", r->x[b].x, r->x[b].y, r->x[b].z);
    return tb_done(&tb);
}

void sim_history_from_world(const world *w, sim_history_row *r)
{
    const scenario *s = &w->def;
    const world_state *st = &w->st;
    memset(r, 0, sizeof *r);
    r->t = st->t;
    for (int c = 0; c < s->n_cranes; c++) {
        r->radius_m[c] = st->crane[c].radius_m;
        r->capacity_pct[c] = st->crane[c].capacity_pct;
        r->hook[c] = world_hook_position(w, c);
        for (int a = 0; a < s->cranes[c].n_axes; a++)
            r->axis[c][a] = st->crane[c].q[a];
    }
    for (int i = 0; i < s->n_ropes; i++)
        r->tension_n[i] = st->rope[i].tension_n;
    for (int b = 0; b < s->n_bodies; b++) {
        r->x[b] = st->body[b].x;
        r->v[b] = st->body[b].v;
        r->q[b] = st->body[b].q;
    }
}

int sim_json_string(char *buf, size_t cap, const char *s)
{
    textbuf tb = {buf, cap, 0, cap == 0};
    tb_printf(&tb, "\"");
    for (const unsigned char *p = (const unsigned char *)s; *p; p++) {
        if (*p == '"' || *p == '\\')
            tb_printf(&tb, "\\%c", *p);
        else if (*p == '\n')
            tb_printf(&tb, "\\n");
        else if (*p == '\t')
            tb_printf(&tb, "\\t");
        else if (*p < 0x20 || *p == 0x7f)
            tb_printf(&tb, "\\u%04x", *p);
        else
            tb_printf(&tb, "%c", *p);
    }
    tb_printf(&tb, "\"");
    return tb_done(&tb);
}

int sim_json_number(char *buf, size_t cap, double v)
{
    textbuf tb = {buf, cap, 0, cap == 0};
    if (isfinite(v))
        tb_printf(&tb, "%.9g", v);
    else
        tb_printf(&tb, "null");
    return tb_done(&tb);
}
