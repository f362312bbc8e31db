/*
 * output.c: the CSV time history and the JSON-lines events of crane-sim.
 *
 * CSV columns (docs/crane-sim.md): t, then per crane C.radius_m, C.capacity_pct, C.hook_x,
 * C.hook_y, C.hook_z; per rope and sling leg R.tension_n; per load L.x, L.y, L.z; then the
 * extras: per crane one column per axis (C.<axis-id>), per load L.vx, L.vy, L.vz,
 * L.yaw_deg, per hook block H.x, H.y, H.z. Numbers are printed with 9 significant digits,
 * enough to round-trip a float and to see millimetres on a kilometre-sized site.
 */
#include "output.h"

#include <inttypes.h>
#include <math.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

double out_heading(quat q)
{
    /* Body x axis rotated into the world: first column of the rotation matrix. */
    double xx = 1.0 - 2.0 * (q.y * q.y + q.z * q.z);
    double xy = 2.0 * (q.x * q.y + q.w * q.z);
    return atan2(xy, xx);
}

/* A header cell: ids are scenario text, so quote them if they contain CSV syntax. */
static void csv_name(FILE *f, const char *id, const char *suffix)
{
    if (strpbrk(id, ",\"\r\n")) {
        fputc('"', f);
        for (const char *p = id; *p; p++) {
            if (*p == '"')
                fputc('"', f);
            fputc(*p, f);
        }
        fprintf(f, ".%s\"", suffix);
    } else {
        fprintf(f, "%s.%s", id, suffix);
    }
}

static void csv_num(FILE *f, double v)
{
    fprintf(f, ",%.9g", v);
}

int out_csv_header(FILE *f, const scenario *s)
{
    static const char *const crane_cols[] = {"radius_m", "capacity_pct", "hook_x", "hook_y",
                                             "hook_z"};
    static const char *const load_cols[] = {"x", "y", "z"};
    static const char *const load_extra[] = {"vx", "vy", "vz", "yaw_deg"};

    fputs("t", f);
    for (int c = 0; c < s->n_cranes; c++)
        for (size_t k = 0; k < sizeof crane_cols / sizeof *crane_cols; k++)
            fputc(',', f), csv_name(f, s->cranes[c].id, crane_cols[k]);
    for (int r = 0; r < s->n_ropes; r++)
        fputc(',', f), csv_name(f, s->ropes[r].id, "tension_n");
    for (int b = 0; b < s->n_bodies; b++)
        if (s->bodies[b].kind == BODY_LOAD)
            for (size_t k = 0; k < 3; k++)
                fputc(',', f), csv_name(f, s->bodies[b].id, load_cols[k]);
    /* Extras, after the stable columns so that positional readers keep working. */
    for (int c = 0; c < s->n_cranes; c++)
        for (int a = 0; a < s->cranes[c].n_axes; a++)
            fputc(',', f), csv_name(f, s->cranes[c].id, s->cranes[c].axes[a].id);
    for (int b = 0; b < s->n_bodies; b++)
        if (s->bodies[b].kind == BODY_LOAD)
            for (size_t k = 0; k < 4; k++)
                fputc(',', f), csv_name(f, s->bodies[b].id, load_extra[k]);
    for (int b = 0; b < s->n_bodies; b++)
        if (s->bodies[b].kind == BODY_HOOK)
            for (size_t k = 0; k < 3; k++)
                fputc(',', f), csv_name(f, s->bodies[b].id, load_cols[k]);
    fputc('\n', f);
    return ferror(f) ? -1 : 0;
}

int out_csv_row(FILE *f, const world *w)
{
    const scenario *s = world_scenario(w);
    const world_state *st = world_get_state(w);

    fprintf(f, "%.6f", st->t);
    for (int c = 0; c < s->n_cranes; c++) {
        vec3 h = world_hook_position(w, c);
        csv_num(f, st->crane[c].radius_m);
        csv_num(f, st->crane[c].capacity_pct);
        csv_num(f, h.x);
        csv_num(f, h.y);
        csv_num(f, h.z);
    }
    for (int r = 0; r < s->n_ropes; r++)
        csv_num(f, st->rope[r].tension_n);
    for (int b = 0; b < s->n_bodies; b++)
        if (s->bodies[b].kind == BODY_LOAD) {
            csv_num(f, st->body[b].x.x);
            csv_num(f, st->body[b].x.y);
            csv_num(f, st->body[b].x.z);
        }
    for (int c = 0; c < s->n_cranes; c++)
        for (int a = 0; a < s->cranes[c].n_axes; a++)
            csv_num(f, st->crane[c].q[a]);
    for (int b = 0; b < s->n_bodies; b++)
        if (s->bodies[b].kind == BODY_LOAD) {
            csv_num(f, st->body[b].v.x);
            csv_num(f, st->body[b].v.y);
            csv_num(f, st->body[b].v.z);
            csv_num(f, out_heading(st->body[b].q) * (180.0 / M_PI));
        }
    for (int b = 0; b < s->n_bodies; b++)
        if (s->bodies[b].kind == BODY_HOOK) {
            csv_num(f, st->body[b].x.x);
            csv_num(f, st->body[b].x.y);
            csv_num(f, st->body[b].x.z);
        }
    fputc('\n', f);
    return ferror(f) ? -1 : 0;
}

/* A JSON string: quotes, backslashes and control characters escaped. */
static void json_str(FILE *f, const char *s)
{
    fputc('"', f);
    for (const unsigned char *p = (const unsigned char *)s; *p; p++) {
        if (*p == '"' || *p == '\\')
            fputc('\\', f), fputc(*p, f);
        else if (*p == '\n')
            fputs("\\n", f);
        else if (*p == '\t')
            fputs("\\t", f);
        else if (*p < 0x20 || *p == 0x7f)
            fprintf(f, "\\u%04x", *p);
        else
            fputc(*p, f);
    }
    fputc('"', f);
}

/* A JSON number; JSON has no NaN or infinity, so those become null. */
static void json_num(FILE *f, double v)
{
    if (isfinite(v))
        fprintf(f, "%.9g", v);
    else
        fputs("null", f);
}

int out_event_json(FILE *f, const sim_event *e, double t)
{
    fprintf(f, "{\"tick\":%" PRIu64 ",\"t\":", e->tick);
    json_num(f, t);
    fputs(",\"type\":", f);
    json_str(f, sim_event_name(e->type));
    fputs(",\"a\":", f);
    json_str(f, e->a);
    fputs(",\"b\":", f);
    json_str(f, e->b);
    switch (e->type) {
    case EV_COLLISION:
        fputs(",\"point\":[", f);
        json_num(f, e->point.x);
        fputc(',', f);
        json_num(f, e->point.y);
        fputc(',', f);
        json_num(f, e->point.z);
        fputs("],\"speed_mps\":", f);
        json_num(f, e->value);
        break;
    case EV_COLLISION_END: /* the world reports no point for a separation */
    case EV_COMPLETE:
        break;
    case EV_OVERLOAD_WARNING:
    case EV_OVERLOAD_CUTOUT:
    case EV_OVERLOAD_CLEAR:
        fputs(",\"capacity_pct\":", f);
        json_num(f, e->value);
        break;
    default:
        fputs(",\"value\":", f);
        json_num(f, e->value);
        break;
    }
    fputs("}\n", f);
    return ferror(f) ? -1 : 0;
}

int out_signal_json(FILE *f, const script_cmd *sig, uint64_t tick, double t)
{
    fprintf(f, "{\"tick\":%" PRIu64 ",\"t\":", tick);
    json_num(f, t);
    fputs(",\"type\":\"signal\",\"name\":", f);
    json_str(f, sig->word);
    if (sig->on)
        fputs(",\"modifier\":\"MOVE_SLOWLY\"", f);
    fprintf(f, ",\"line\":%d}\n", sig->line);
    return ferror(f) ? -1 : 0;
}

void out_event_text(char *buf, size_t n, const sim_event *e, double t)
{
    switch (e->type) {
    case EV_COLLISION:
        snprintf(buf, n, "t=%9.3f  collision        %s / %s at (%.2f, %.2f, %.2f), %.2f m/s", t,
                 e->a, e->b, e->point.x, e->point.y, e->point.z, e->value);
        break;
    case EV_COLLISION_END:
        snprintf(buf, n, "t=%9.3f  collision_end    %s / %s", t, e->a, e->b);
        break;
    case EV_COMPLETE:
        snprintf(buf, n, "t=%9.3f  complete         %s on %s", t, e->a, e->b);
        break;
    case EV_OVERLOAD_WARNING:
    case EV_OVERLOAD_CUTOUT:
    case EV_OVERLOAD_CLEAR:
        snprintf(buf, n, "t=%9.3f  %-16s %s%s%s at %.1f %%", t, sim_event_name(e->type), e->a,
                 e->b[0] ? " " : "", e->b, e->value);
        break;
    default:
        snprintf(buf, n, "t=%9.3f  %-16s %s%s%s (%.6g)", t, sim_event_name(e->type), e->a,
                 e->b[0] ? " " : "", e->b, e->value);
        break;
    }
}
