/*
 * output.c: the CSV time history and the JSON-lines events of crane-sim, both formatted by
 * common/ (history.c, events_json.c) as the client's are.
 *
 * CSV columns (docs/crane-sim.md): t, then per crane C.radius_m, C.capacity_pct, C.hook_x,
 * C.hook_y, C.hook_z; per rope and sling leg R.tension_n; per load L.x, L.y, L.z; then the
 * extras: per crane one column per axis (C.<axis-id>), per load L.vx, L.vy, L.vz,
 * L.yaw_deg, per hook block H.x, H.y, H.z. Numbers are printed with 9 significant digits,
 * enough to round-trip a float and to see millimetres on a kilometre-sized site.
 */
#include "output.h"

/* The CSV lines themselves come from common/history.c, shared with the headless client.
 * 16 KiB holds the longest possible line (every limit of sim.h at its maximum). */
#define OUT_LINE_MAX 16384

int out_csv_header(FILE *f, const scenario *s)
{
    char line[OUT_LINE_MAX];
    if (sim_history_header(line, sizeof line, s) < 0)
        return -1;
    fputs(line, f);
    fputc('\n', f);
    return ferror(f) ? -1 : 0;
}

int out_csv_row(FILE *f, const world *w)
{
    sim_history_row row;
    char line[OUT_LINE_MAX];
    sim_history_from_world(w, &row);
    if (sim_history_format(line, sizeof line, world_scenario(w), &row) < 0)
        return -1;
    fputs(line, f);
    fputc('\n', f);
    return ferror(f) ? -1 : 0;
}

int out_event_line(FILE *f, const sim_event_line *e)
{
    char line[SIM_EVENT_JSON_MAX];
    if (sim_event_json(line, sizeof line, e) < 0)
        return -1;
    fputs(line, f);
    fputc('\n', f);
    return ferror(f) ? -1 : 0;
}

int out_event_json(FILE *f, const sim_event *e, double dt)
{
    return out_event_line(f, &(sim_event_line){.type = sim_event_name(e->type),
                                               .tick = e->tick,
                                               .t = (double)e->tick * dt,
                                               .a = e->a,
                                               .b = e->b,
                                               .point = e->point,
                                               .value = e->value});
}

void out_signal_words(char *buf, size_t n, const script_cmd *sig, const scenario *s)
{
    int to = sig->crane >= 0 && sig->crane < s->n_cranes;
    snprintf(buf, n, "%s%s%s%s", sig->word, sig->on ? " MOVE_SLOWLY" : "", to ? " to " : "",
             to ? s->cranes[sig->crane].id : "");
}

int out_signal_json(FILE *f, const script_cmd *sig, const scenario *s, uint64_t tick, double dt)
{
    char b[2 * SIM_ID_LEN + 2];
    out_signal_words(b, sizeof b, sig, s);
    return out_event_line(f, &(sim_event_line){.type = "signal",
                                               .tick = tick,
                                               .t = (double)tick * dt,
                                               .a = OUT_SCRIPT_WHO,
                                               .b = b,
                                               .value = sig->axis,
                                               .line = sig->line});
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
