/*
 * assess_rules.c: the "assessment" object of a scenario (docs/scenario-format.md), read
 * over the defaults of assess_rules_default(). The only file of assess/ that includes
 * cJSON. It reads the resolved scenario JSON a session and a recording carry, so a
 * recording's debrief is scored by the rules it was run with. Like the scenario loader it
 * refuses an unknown key or a value out of range with the JSON path that is to blame.
 */
#include "assess.h"

#include <cjson/cJSON.h>

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

typedef struct {
    const char *name;
    char *err;
    size_t errlen;
} rd_ctx;

static int fail(rd_ctx *c, int code, const char *path, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static int fail(rd_ctx *c, int code, const char *path, const char *fmt, ...)
{
    char msg[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    snprintf(c->err, c->errlen, "%s: %s: %s", c->name, path, msg);
    return code;
}

/* Every key of o must be in keys (NULL-terminated). */
static int known_keys(rd_ctx *c, const cJSON *o, const char *path, const char *const *keys)
{
    if (!cJSON_IsObject(o))
        return fail(c, SIM_ESCHEMA, path, "expected an object");
    for (const cJSON *it = o->child; it; it = it->next) {
        int ok = 0;
        for (int k = 0; keys[k] && !ok; k++)
            ok = it->string && strcmp(it->string, keys[k]) == 0;
        if (!ok)
            return fail(c, SIM_ESCHEMA, path, "unknown key '%s'", it->string ? it->string : "");
    }
    return 0;
}

/* An optional number in [lo, hi] into *out (unchanged when absent). */
static int num(rd_ctx *c, const cJSON *o, const char *path, const char *key, double lo, double hi,
               double *out)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    if (!v)
        return 0;
    if (!cJSON_IsNumber(v) || !isfinite(v->valuedouble))
        return fail(c, SIM_ESCHEMA, path, "'%s' must be a number", key);
    if (v->valuedouble < lo || v->valuedouble > hi)
        return fail(c, SIM_ESCHEMA, path, "'%s' = %g is outside %g..%g", key, v->valuedouble, lo,
                    hi);
    *out = v->valuedouble;
    return 0;
}

#define TRY(x)                                                                                     \
    do {                                                                                           \
        int rc_ = (x);                                                                             \
        if (rc_ != 0)                                                                              \
            return rc_;                                                                            \
    } while (0)

#define POINTS_MAX 1000.0

static int read_bands(rd_ctx *c, const cJSON *arr, as_rules *r)
{
    const char *path = "/assessment/collisions";
    if (!cJSON_IsArray(arr))
        return fail(c, SIM_ESCHEMA, path, "expected an array of {max_speed_mps, points}");
    int n = cJSON_GetArraySize(arr);
    if (n > AS_MAX_BANDS)
        return fail(c, SIM_ELIMIT, path, "%d bands, at most %d", n, AS_MAX_BANDS);
    static const char *const keys[] = {"max_speed_mps", "points", "notes", NULL};
    for (int i = 0; i < n; i++) {
        char p[64];
        snprintf(p, sizeof p, "%s/%d", path, i);
        const cJSON *b = cJSON_GetArrayItem(arr, i);
        TRY(known_keys(c, b, p, keys));
        as_band band = {.max_speed_mps = INFINITY, .points = 0};
        TRY(num(c, b, p, "max_speed_mps", 0, 1e3, &band.max_speed_mps));
        if (!cJSON_GetObjectItemCaseSensitive(b, "points"))
            return fail(c, SIM_ESCHEMA, p, "'points' is missing");
        TRY(num(c, b, p, "points", 0, POINTS_MAX, &band.points));
        if (i > 0 && !(band.max_speed_mps > r->bands[i - 1].max_speed_mps))
            return fail(c, SIM_ESCHEMA, p, "max_speed_mps must ascend (%g after %g)",
                        band.max_speed_mps, r->bands[i - 1].max_speed_mps);
        r->bands[i] = band;
    }
    r->n_bands = n;
    return 0;
}

static int find_obstacle(const scenario *sc, const char *id)
{
    for (int i = 0; i < sc->n_obstacles; i++)
        if (strcmp(sc->obstacles[i].id, id) == 0)
            return i;
    return -1;
}

/* A string field naming something, copied into out (SIM_ID_LEN). */
static int id_field(rd_ctx *c, const cJSON *o, const char *path, const char *key, char *out)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    if (!cJSON_IsString(v) || !v->valuestring[0])
        return fail(c, SIM_ESCHEMA, path, "'%s' must be an id", key);
    if (strlen(v->valuestring) >= SIM_ID_LEN)
        return fail(c, SIM_ELIMIT, path, "'%s' is longer than %d bytes", key, SIM_ID_LEN - 1);
    snprintf(out, SIM_ID_LEN, "%s", v->valuestring);
    return 0;
}

static int xy(rd_ctx *c, const cJSON *o, const char *path, const char *key, double out[2])
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    if (!cJSON_IsArray(v) || cJSON_GetArraySize(v) != 2)
        return fail(c, SIM_ESCHEMA, path, "'%s' must be [x, y] (m)", key);
    for (int i = 0; i < 2; i++) {
        const cJSON *e = cJSON_GetArrayItem(v, i);
        if (!cJSON_IsNumber(e) || !isfinite(e->valuedouble))
            return fail(c, SIM_ESCHEMA, path, "'%s' must be [x, y] (m)", key);
        out[i] = e->valuedouble;
    }
    return 0;
}

static int read_course(rd_ctx *c, const cJSON *arr, const scenario *sc, as_rules *r)
{
    const char *path = "/assessment/course";
    if (!cJSON_IsArray(arr))
        return fail(c, SIM_ESCHEMA, path, "expected an array of rules");
    int n = cJSON_GetArraySize(arr);
    if (n > AS_MAX_COURSE)
        return fail(c, SIM_ELIMIT, path, "%d rules, at most %d", n, AS_MAX_COURSE);
    static const char *const ball_keys[] = {"kind", "id", "obstacle", "points", "notes", NULL};
    static const char *const chain_keys[] = {"kind",   "id",     "body",  "chain_length_m",
                                             "region", "points", "notes", NULL};
    static const char *const region_keys[] = {"min", "max", "notes", NULL};
    for (int i = 0; i < n; i++) {
        char p[64], rp[80];
        snprintf(p, sizeof p, "%s/%d", path, i);
        const cJSON *o = cJSON_GetArrayItem(arr, i);
        const cJSON *kind = cJSON_GetObjectItemCaseSensitive(o, "kind");
        as_course_rule *cr = &r->course[i];
        memset(cr, 0, sizeof *cr);
        cr->obstacle = cr->body = -1;
        cr->points = 5;
        char ref[SIM_ID_LEN];
        if (!cJSON_IsObject(o) || !cJSON_IsString(kind))
            return fail(c, SIM_ESCHEMA, p,
                        "a rule needs a 'kind' (ball_knocked, chain_off_ground)");
        if (strcmp(kind->valuestring, "ball_knocked") == 0) {
            TRY(known_keys(c, o, p, ball_keys));
            cr->kind = AS_BALL_KNOCKED;
            TRY(id_field(c, o, p, "obstacle", ref));
            if ((cr->obstacle = find_obstacle(sc, ref)) < 0)
                return fail(c, SIM_ESCHEMA, p, "no obstacle '%s'", ref);
        } else if (strcmp(kind->valuestring, "chain_off_ground") == 0) {
            TRY(known_keys(c, o, p, chain_keys));
            cr->kind = AS_CHAIN_OFF_GROUND;
            TRY(id_field(c, o, p, "body", ref));
            if ((cr->body = scenario_find_body(sc, ref)) < 0)
                return fail(c, SIM_ESCHEMA, p, "no hook or load '%s'", ref);
            if (!cJSON_GetObjectItemCaseSensitive(o, "chain_length_m"))
                return fail(c, SIM_ESCHEMA, p, "'chain_length_m' is missing");
            TRY(num(c, o, p, "chain_length_m", 0, 100, &cr->chain_length_m));
            const cJSON *reg = cJSON_GetObjectItemCaseSensitive(o, "region");
            snprintf(rp, sizeof rp, "%s/region", p);
            if (!reg)
                return fail(c, SIM_ESCHEMA, p, "'region' is missing");
            TRY(known_keys(c, reg, rp, region_keys));
            TRY(xy(c, reg, rp, "min", cr->region_min));
            TRY(xy(c, reg, rp, "max", cr->region_max));
            if (!(cr->region_min[0] <= cr->region_max[0] && cr->region_min[1] <= cr->region_max[1]))
                return fail(c, SIM_ESCHEMA, rp, "'min' must not exceed 'max'");
        } else {
            return fail(c, SIM_ESCHEMA, p, "unknown kind '%s' (ball_knocked, chain_off_ground)",
                        kind->valuestring);
        }
        if (cJSON_GetObjectItemCaseSensitive(o, "id"))
            TRY(id_field(c, o, p, "id", cr->id));
        else
            snprintf(cr->id, sizeof cr->id, "%s", ref);
        TRY(num(c, o, p, "points", 0, POINTS_MAX, &cr->points));
    }
    r->n_course = n;
    return 0;
}

static int read_rules(rd_ctx *c, const cJSON *as, const scenario *sc, as_rules *r)
{
    static const char *const keys[] = {"max_points",
                                       "pass_points",
                                       "time",
                                       "incomplete_points",
                                       "collisions",
                                       "lmi_warning_points",
                                       "lmi_cutout_points",
                                       "landing_sway",
                                       "stop_response",
                                       "motion_response",
                                       "course",
                                       "notes",
                                       NULL};
    static const char *const time_keys[] = {"reference_s", "points_per_s", "max_points", "notes",
                                            NULL};
    static const char *const sway_keys[] = {"limit_deg", "points", "notes", NULL};
    static const char *const stop_keys[] = {
        "limit_s", "emergency_limit_s", "points", "rest_fraction", "notes", NULL};
    static const char *const motion_keys[] = {"limit_s",  "window_s", "points",
                                              "fraction", "notes",    NULL};
    const char *p = "/assessment";
    TRY(known_keys(c, as, p, keys));
    TRY(num(c, as, p, "max_points", 1, POINTS_MAX, &r->max_points));
    TRY(num(c, as, p, "pass_points", 0, POINTS_MAX, &r->pass_points));
    TRY(num(c, as, p, "incomplete_points", 0, POINTS_MAX, &r->incomplete_points));
    TRY(num(c, as, p, "lmi_warning_points", 0, POINTS_MAX, &r->lmi_warning_points));
    TRY(num(c, as, p, "lmi_cutout_points", 0, POINTS_MAX, &r->lmi_cutout_points));
    const cJSON *o;
    if ((o = cJSON_GetObjectItemCaseSensitive(as, "time"))) {
        const char *tp = "/assessment/time";
        TRY(known_keys(c, o, tp, time_keys));
        TRY(num(c, o, tp, "reference_s", 0, 1e6, &r->reference_s));
        TRY(num(c, o, tp, "points_per_s", 0, POINTS_MAX, &r->time_points_per_s));
        TRY(num(c, o, tp, "max_points", 0, POINTS_MAX, &r->time_max_points));
    }
    if ((o = cJSON_GetObjectItemCaseSensitive(as, "collisions")))
        TRY(read_bands(c, o, r));
    if ((o = cJSON_GetObjectItemCaseSensitive(as, "landing_sway"))) {
        const char *sp = "/assessment/landing_sway";
        double deg = r->sway_limit_rad / SIM_DEG;
        TRY(known_keys(c, o, sp, sway_keys));
        TRY(num(c, o, sp, "limit_deg", 0, 90, &deg));
        TRY(num(c, o, sp, "points", 0, POINTS_MAX, &r->sway_points));
        r->sway_limit_rad = deg * SIM_DEG;
    }
    if ((o = cJSON_GetObjectItemCaseSensitive(as, "stop_response"))) {
        const char *sp = "/assessment/stop_response";
        TRY(known_keys(c, o, sp, stop_keys));
        TRY(num(c, o, sp, "limit_s", 0, 600, &r->stop_limit_s));
        TRY(num(c, o, sp, "emergency_limit_s", 0, 600, &r->estop_limit_s));
        TRY(num(c, o, sp, "points", 0, POINTS_MAX, &r->stop_points));
        TRY(num(c, o, sp, "rest_fraction", 0, 1, &r->rest_fraction));
    }
    if ((o = cJSON_GetObjectItemCaseSensitive(as, "motion_response"))) {
        const char *mp = "/assessment/motion_response";
        TRY(known_keys(c, o, mp, motion_keys));
        TRY(num(c, o, mp, "limit_s", 0, 600, &r->motion_limit_s));
        TRY(num(c, o, mp, "window_s", 0, 3600, &r->motion_window_s));
        TRY(num(c, o, mp, "points", 0, POINTS_MAX, &r->motion_points));
        TRY(num(c, o, mp, "fraction", 0, 1, &r->motion_fraction));
    }
    if ((o = cJSON_GetObjectItemCaseSensitive(as, "course")))
        TRY(read_course(c, o, sc, r));
    return 0;
}

int assess_rules_parse(as_rules *out, const scenario *sc, const char *json, size_t len,
                       const char *name, char *err, size_t errlen)
{
    rd_ctx c = {.name = name ? name : "scenario", .err = err, .errlen = errlen};
    if (errlen)
        err[0] = '\0';
    assess_rules_default(out);
    const char *end = NULL;
    cJSON *root = cJSON_ParseWithLengthOpts(json, len, &end, 0);
    if (!root) {
        size_t at = end && end >= json ? (size_t)(end - json) : 0;
        return fail(&c, SIM_EPARSE, "", "malformed JSON at byte %zu", at);
    }
    const cJSON *as = cJSON_GetObjectItemCaseSensitive(root, "assessment");
    int rc = as ? read_rules(&c, as, sc, out) : 0;
    cJSON_Delete(root);
    if (rc != 0)
        assess_rules_default(out);
    return rc;
}
