/*
 * replay.c: crane-sim --replay. Opens a recording, re-simulates it from its first keyframe
 * to its last step with rec_player, and writes what a scripted run writes: the CSV rows by
 * the same rule (the first step at or after each 1/rate s, and the last state), the
 * recorded events as JSON lines, and the final hash. A stored hash the re-simulation does
 * not match is an error (exit 1) and is named on stderr with its step; damage in the file
 * is a warning, and the intact part is replayed.
 */
#include "replay.h"

#include "output.h"
#include "protocol.h"
#include "record.h"
#include "sim.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#ifndef CRANE_BUILD_ID
#define CRANE_BUILD_ID "unknown"
#endif

/* One recorded event as a JSON line, as a scripted run writes it (no "seq"): the world's
 * events and the server's (signals, joins, instructor actions) alike go through common's
 * writer, so a replay's line of a type reads as the live run's and the clients'. */
static int event_line(FILE *f, const rec_event *e, double dt)
{
    return out_event_line(f, &(sim_event_line){.type = proto_event_name(e->type),
                                               .tick = e->tick,
                                               .t = (double)e->tick * dt,
                                               .a = e->a,
                                               .b = e->b,
                                               .point = e->point,
                                               .value = e->value});
}

static FILE *open_out(const char *path)
{
    if (!path)
        return NULL;
    if (strcmp(path, "-") == 0)
        return stdout;
    FILE *f = fopen(path, "w");
    if (!f)
        perror(path);
    return f;
}

static int close_out(FILE *f)
{
    if (!f)
        return 0;
    int bad = ferror(f);
    bad |= (f == stdout ? fflush(f) : fclose(f)) != 0;
    return bad ? -1 : 0;
}

int sim_replay_main(const sim_replay_options *o)
{
    char err[1024];
    rec_reader *r = NULL;
    rec_player *p = NULL;
    if (rec_reader_open(&r, o->path, CRANE_BUILD_ID, err, sizeof err) != 0) {
        fprintf(stderr, "crane-sim: --replay: %s\n", err);
        return 2;
    }
    const rec_info *info = rec_reader_info(r);
    if (info->damaged)
        fprintf(stderr,
                "crane-sim: --replay: %s: %s; replaying the intact part (to step %" PRIu64 ")\n",
                o->path, info->damage, info->last_step);
    if (info->other_build)
        fprintf(stderr, "crane-sim: --replay: %s was recorded by build %s, this is %s\n", o->path,
                rec_reader_header(r)->build_id, CRANE_BUILD_ID);
    if (rec_player_create(&p, r, err, sizeof err) != 0) {
        fprintf(stderr, "crane-sim: --replay: %s\n", err);
        rec_reader_close(r);
        return 2;
    }
    int status = 0;
    const double dt = rec_reader_header(r)->dt;
    world *w = rec_player_world(p);
    FILE *csv = open_out(o->csv_path), *events = open_out(o->events_path);
    if ((o->csv_path && !csv) || (o->events_path && !events)) {
        status = 2;
        goto done;
    }
    int64_t last_row = -1;
    uint64_t last_row_tick = 0;
    if (csv) {
        if (out_csv_header(csv, world_scenario(w)) || out_csv_row(csv, w))
            status = 1;
        last_row = 0;
        last_row_tick = world_get_state(w)->tick;
    }
    /* Events of the first step happened before any step (joins before the session moved):
     * the player hands out only the events of the steps it makes. */
    int n_all = 0;
    const rec_event *all = rec_reader_events(r, &n_all);
    for (int i = 0; events && i < n_all && all[i].tick <= info->first_step; i++)
        if (event_line(events, &all[i], dt))
            status = 1;
    rec_step_result res;
    while (status == 0 && rec_player_advance(p, &res) == 0) {
        const world_state *st = world_get_state(w);
        if (res.diverged)
            fprintf(stderr,
                    "crane-sim: --replay: DIVERGED at step %" PRIu64 ": state hash %016" PRIx64
                    ", recorded %016" PRIx64 "\n",
                    st->tick, res.actual, res.expected);
        for (int i = 0; events && i < res.n_events; i++)
            if (event_line(events, &res.events[i], dt))
                status = 1;
        if (csv) {
            int64_t row = o->rate > 0 ? (int64_t)floor(st->t * o->rate + 1e-9) : (int64_t)st->tick;
            if (row > last_row) {
                if (out_csv_row(csv, w))
                    status = 1;
                last_row = row;
                last_row_tick = st->tick;
            }
        }
    }
    if (csv && status == 0 && last_row_tick != world_get_state(w)->tick && out_csv_row(csv, w))
        status = 1;
    if (rec_player_divergences(p) > 0) {
        fprintf(stderr, "crane-sim: --replay: %d stored state hashes did not match\n",
                rec_player_divergences(p));
        status = 1;
    }
    if (o->hash && status == 0)
        fprintf(csv == stdout || events == stdout ? stderr : stdout, "%016" PRIx64 "\n",
                world_hash(w));
done:
    if (close_out(csv) || close_out(events)) {
        fprintf(stderr, "crane-sim: --replay: write error\n");
        status = status ? status : 1;
    }
    rec_player_destroy(p);
    rec_reader_close(r);
    return status;
}
