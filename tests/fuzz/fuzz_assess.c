/*
 * fuzz_assess.c: libFuzzer target for the assessment rules (assess/assess_rules.c), the
 * "assessment" object of a scenario's JSON. Any byte string must be refused with an error
 * code and a terminated message that names the JSON path, or read into rules that hold
 * what docs/scenario-format.md promises: bands that ascend, course rules that name an
 * obstacle or a body of the scenario, numbers in their ranges. The scenario is a fixed
 * one built here (two obstacles, a hook), so the fuzzer reads no files.
 */
#include "assess.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static scenario *sc;
    if (!sc) {
        sc = calloc(1, sizeof *sc);
        if (!sc)
            return 0;
        sc->dt = 1.0 / 120;
        sc->gravity = 9.80665;
        sc->n_obstacles = 2;
        strcpy(sc->obstacles[0].id, "pole1_ball");
        strcpy(sc->obstacles[1].id, "pole2");
        sc->n_bodies = 1;
        strcpy(sc->bodies[0].id, "ball");
    }
    as_rules r;
    char err[256];
    memset(err, 0x55, sizeof err);
    int rc = assess_rules_parse(&r, sc, (const char *)data, size, "fuzz.json", err, sizeof err);
    if (!memchr(err, '\0', sizeof err))
        abort();
    if (rc != 0) {
        if (rc != SIM_EPARSE && rc != SIM_ESCHEMA && rc != SIM_ELIMIT)
            abort();
        if (strncmp(err, "fuzz.json: ", 11) != 0)
            abort();
        return 0;
    }
    if (r.n_bands < 0 || r.n_bands > AS_MAX_BANDS || r.n_course < 0 || r.n_course > AS_MAX_COURSE)
        abort();
    for (int i = 1; i < r.n_bands; i++)
        if (!(r.bands[i].max_speed_mps > r.bands[i - 1].max_speed_mps))
            abort();
    for (int i = 0; i < r.n_course; i++) {
        const as_course_rule *c = &r.course[i];
        if (c->kind == AS_BALL_KNOCKED && (c->obstacle < 0 || c->obstacle >= sc->n_obstacles))
            abort();
        if (c->kind == AS_CHAIN_OFF_GROUND && (c->body < 0 || c->body >= sc->n_bodies))
            abort();
        if (!memchr(c->id, '\0', sizeof c->id) || !(c->points >= 0))
            abort();
    }
    if (!(r.max_points >= 1) || !isfinite(r.sway_limit_rad) || !(r.stop_limit_s >= 0))
        abort();
    assess *a = assess_create(sc, &r);
    if (a) {
        assess_signal(a, 1, SIG_STOP);
        assess_signal(a, 2, SIG__COUNT); /* not a signal: ignored */
        int n = 0;
        assess_signals(a, &n);
        if (n != 1)
            abort();
        assess_destroy(a);
    }
    return 0;
}
