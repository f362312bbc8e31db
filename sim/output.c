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

/* JSON strings and numbers are formatted by common/history.c (shared with the headless client); ids
 * and names are short (SIM_ID_LEN), so their escaped form always fits the buffer. */
static void json_str(FILE *f, const char *s)
{
    char b[512];
    fputs(sim_json_string(b, sizeof b, s) >= 0 ? b : "null", f);
}

static void json_num(FILE *f, double v)
{
    char b[64];
    fputs(sim_json_number(b, sizeof b, v) >= 0 ? b : "null", f);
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
