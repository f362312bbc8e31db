/*
 * scenario.c: the scenario loader. Reads a scenario JSON file (and the crane definition
 * files it references), inlines the definitions, applies "--set" overrides, validates
 * every field with its JSON path and fills the fixed-size scenario struct of sim.h.
 *
 * This is the only file that includes cJSON. The format is documented field by field in
 * docs/scenario-format.md; keep the two in step. Errors are "FILE: /json/path: what is
 * wrong" (parse errors "FILE:LINE:COL: ..."), and the first error wins.
 */
#include "sim_local.h"

#include <cjson/cJSON.h>

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PATH_LEN 256    /* JSON paths and file names in messages */
#define COORD_MAX 1.0e5 /* |coordinate| and sizes (m): a site is not 100 km wide */
#define MASS_MAX 5.0e6  /* kg: the heaviest lifts ever made are under 50,000 t */
#define DEG (M_PI / 180.0)

typedef struct {
    const char *file; /* name in messages: the scenario or the definition being read */
    char *err;
    size_t errlen;
    int rc; /* first error, 0 while none */
} ld_ctx;

#define TRY(expr)                                                                                  \
    do {                                                                                           \
        if ((expr) != 0)                                                                           \
            return c->rc;                                                                          \
    } while (0)

#if defined(__GNUC__)
#define LD_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define LD_PRINTF(f, a)
#endif

static int ld_fail(ld_ctx *c, int code, const char *path, const char *fmt, ...) LD_PRINTF(4, 5);

/* Records the first error only: later ones are usually consequences of it. */
static int ld_fail(ld_ctx *c, int code, const char *path, const char *fmt, ...)
{
    if (c->rc == 0) {
        c->rc = code;
        if (c->err && c->errlen > 0) {
            int n = snprintf(c->err, c->errlen, "%s: %s: ", c->file, path[0] ? path : "/");
            if (n >= 0 && (size_t)n < c->errlen) {
                va_list ap;
                va_start(ap, fmt);
                vsnprintf(c->err + n, c->errlen - (size_t)n, fmt, ap);
                va_end(ap);
            }
        }
    }
    return c->rc;
}

/* JSON pointer of a member: '~' and '/' in keys are escaped as RFC 6901 says. The pointer is
 * built in a local buffer, so out may be base itself (path_key(p, p, "id") extends p). */
static void path_key(char *out, const char *base, const char *key)
{
    char buf[PATH_LEN];
    int w = snprintf(buf, sizeof buf, "%s/", base);
    size_t n = w < 0 ? 0 : (size_t)w < sizeof buf ? (size_t)w : sizeof buf - 1;
    for (const char *k = key; *k && n + 3 < PATH_LEN; k++) {
        if (*k == '~' || *k == '/') {
            buf[n++] = '~';
            buf[n++] = *k == '~' ? '0' : '1';
        } else {
            buf[n++] = *k;
        }
    }
    buf[n] = '\0';
    memcpy(out, buf, n + 1);
}

/* The pointer of an array element; out may be base itself, as for path_key. */
static void path_idx(char *out, const char *base, int i)
{
    char buf[PATH_LEN];
    /* A path deeper than PATH_LEN is cut; the message stays readable. */
    if (snprintf(buf, sizeof buf, "%s/%d", base, i) >= PATH_LEN)
        buf[PATH_LEN - 1] = '\0';
    memcpy(out, buf, strlen(buf) + 1);
}

/* ------------------------------------------------------------------------------------------
 * Known keys per object kind. The union of all of them is what an override may create.
 */
static const char *const K_ROOT[] = {"name",           "description",
                                     "physics",        "site",
                                     "cranes",         "hooks",
                                     "loads",          "ropes",
                                     "obstacles",      "targets",
                                     "vantage_points", "deck",
                                     "wind",           "heave_compensation",
                                     "profiles",       "task",
                                     "notes",          NULL};
static const char *const K_PHYSICS[] = {"dt",         "gravity", "sway_damping_ratio",
                                        "prestretch", "notes",   NULL};
static const char *const K_SITE[] = {"ground_z", "ground_friction", "notes", NULL};
static const char *const K_CRANE[] = {"id",    "definition", "position", "yaw_deg", "axes",
                                      "chart", "on_deck",    "notes",    NULL};
static const char *const K_DEF[] = {
    "model",       "family", "base_offset",        "axes",  "tips", "parts",
    "radius_axis", "charts", "additional_mass_kg", "notes", NULL};
static const char *const K_AXIS[] = {"id",    "kind",    "dh",          "min",   "max", "v_max",
                                     "a_max", "initial", "moment_sign", "notes", NULL};
static const char *const K_DH[] = {"a", "alpha_deg", "d", "theta_deg", "notes", NULL};
static const char *const K_TIP[] = {"id", "frame", "offset", "notes", NULL};
static const char *const K_PART[] = {"id", "kind", "frame", "center", "size", "notes", NULL};
static const char *const K_CHART[] = {"id", "rows", "notes", NULL};
static const char *const K_HOOK[] = {"id",       "crane",    "mass_kg", "rigging_mass_kg",
                                     "radius_m", "position", "yaw_deg", "rotator",
                                     "drag_cd",  "friction", "notes",   NULL};
static const char *const K_LOAD[] = {"id",      "mass_kg", "size",     "inertia_kg_m2", "position",
                                     "yaw_deg", "drag_cd", "friction", "notes",         NULL};
static const char *const K_ROPE[] = {"id",
                                     "kind",
                                     "top",
                                     "bottom",
                                     "hoist",
                                     "falls",
                                     "diameter_m",
                                     "modulus_pa",
                                     "fill_factor",
                                     "ea_n",
                                     "stiffness_n_per_m",
                                     "damping_ratio",
                                     "damping_ns_per_m",
                                     "length_m",
                                     "mbl_n",
                                     "notes",
                                     NULL};
static const char *const K_END[] = {"crane", "tip", "body", "point", "notes", NULL};
static const char *const K_OBST[] = {"id",   "kind",    "center", "position",
                                     "size", "yaw_deg", "notes",  NULL};
static const char *const K_TARGET[] = {
    "id", "load", "position", "yaw_deg", "tolerance_m", "tolerance_deg", "settle_s", "notes", NULL};
static const char *const K_VANTAGE[] = {"id", "role", "position", "look_at", "notes", NULL};
static const char *const K_DECK[] = {"heave_amp_m",   "heave_period_s", "roll_amp_deg",
                                     "roll_period_s", "pitch_amp_deg",  "pitch_period_s",
                                     "origin",        "notes",          NULL};
static const char *const K_WIND[] = {
    "speed_mps", "direction_deg", "gust_amp_mps", "gust_period_s", "air_density", "notes", NULL};
static const char *const K_HEAVE[] = {"mode", "lag_s", "notes", NULL};
static const char *const K_PROFILE[] = {"crane", "axis", "v_end", "t_mid",
                                        "tau",   "gain", "notes", NULL};
static const char *const K_TASK[] = {"description", "load", "target", "notes", NULL};

static const char *const *const K_ALL[] = {
    K_ROOT,    K_PHYSICS, K_SITE, K_CRANE, K_DEF,     K_AXIS, K_DH,   K_TIP,
    K_PART,    K_CHART,   K_HOOK, K_LOAD,  K_ROPE,    K_END,  K_OBST, K_TARGET,
    K_VANTAGE, K_DECK,    K_WIND, K_HEAVE, K_PROFILE, K_TASK, NULL};

static int key_in(const char *key, const char *const *keys)
{
    for (; *keys; keys++)
        if (strcmp(key, *keys) == 0)
            return 1;
    return 0;
}

static int key_known_anywhere(const char *key)
{
    for (const char *const *const *k = K_ALL; *k; k++)
        if (key_in(key, *k))
            return 1;
    return 0;
}

/* Edit distance, capped: enough to suggest 'length_m' for 'lenght_m'. */
static int edit_distance(const char *a, const char *b)
{
    int prev[SIM_ID_LEN + 1], cur[SIM_ID_LEN + 1];
    size_t la = strlen(a), lb = strlen(b);
    if (la > SIM_ID_LEN || lb > SIM_ID_LEN)
        return 99;
    for (size_t j = 0; j <= lb; j++)
        prev[j] = (int)j;
    for (size_t i = 1; i <= la; i++) {
        cur[0] = (int)i;
        for (size_t j = 1; j <= lb; j++) {
            int sub = prev[j - 1] + (a[i - 1] != b[j - 1]);
            int del = prev[j] + 1, ins = cur[j - 1] + 1;
            cur[j] = sub < del ? (sub < ins ? sub : ins) : (del < ins ? del : ins);
        }
        memcpy(prev, cur, sizeof(int) * (lb + 1));
    }
    return prev[lb];
}

static const char *closest_key(const char *key, const char *const *keys)
{
    const char *best = NULL;
    int bd = 3; /* more than two edits away is not a typo */
    for (; *keys; keys++) {
        int d = edit_distance(key, *keys);
        if (d < bd) {
            bd = d;
            best = *keys;
        }
    }
    return best;
}

/* ------------------------------------------------------------------------------------------
 * Typed field readers. Each returns 0 or the (recorded) error code. A missing optional
 * field leaves the default in *out.
 */
static int want_object(ld_ctx *c, const cJSON *o, const char *path, const char *const *keys)
{
    if (!cJSON_IsObject(o))
        return ld_fail(c, SIM_ESCHEMA, path, "expected an object");
    for (const cJSON *it = o->child; it; it = it->next) {
        char p[PATH_LEN];
        path_key(p, path, it->string ? it->string : "");
        if (!key_in(it->string ? it->string : "", keys)) {
            const char *near = closest_key(it->string ? it->string : "", keys);
            return ld_fail(c, SIM_ESCHEMA, p, "unknown key '%s'%s%s%s",
                           it->string ? it->string : "", near ? " (did you mean '" : "",
                           near ? near : "", near ? "'?)" : "");
        }
        /* cJSON keeps duplicate keys; a second value silently ignored is a lost edit. */
        for (const cJSON *jt = o->child; jt != it; jt = jt->next)
            if (strcmp(jt->string, it->string) == 0)
                return ld_fail(c, SIM_ESCHEMA, p, "duplicate key '%s'", it->string);
    }
    return 0;
}

static const cJSON *field(const cJSON *o, const char *key)
{
    return cJSON_GetObjectItemCaseSensitive(o, key);
}

static int missing(ld_ctx *c, const char *path)
{
    return ld_fail(c, SIM_ESCHEMA, path, "missing required field");
}

static int get_num(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                   double *out)
{
    char p[PATH_LEN];
    const cJSON *v = field(o, key);
    path_key(p, path, key);
    if (!v)
        return req ? missing(c, p) : 0;
    if (!cJSON_IsNumber(v))
        return ld_fail(c, SIM_ESCHEMA, p, "expected a number");
    if (!isfinite(v->valuedouble))
        return ld_fail(c, SIM_ESCHEMA, p, "not a finite number");
    *out = v->valuedouble;
    return 0;
}

/* A number within [lo, hi]; lo_open makes the lower bound strict (lengths, masses). */
static int get_range(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                     double *out, double lo, int lo_open, double hi)
{
    char p[PATH_LEN];
    double v = *out;
    TRY(get_num(c, o, path, key, req, &v));
    if (!field(o, key))
        return 0;
    path_key(p, path, key);
    if (lo_open && !(v > lo)) {
        if (lo == 0)
            return ld_fail(c, SIM_ESCHEMA, p, "must be > 0 (got %g)", v);
        return ld_fail(c, SIM_ESCHEMA, p, "must be > %g (got %g)", lo, v);
    }
    if (v < lo || v > hi)
        return ld_fail(c, SIM_ESCHEMA, p, "must be between %g and %g (got %g)", lo, hi, v);
    *out = v;
    return 0;
}

static int get_pos(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                   double *out, double hi)
{
    return get_range(c, o, path, key, req, out, 0.0, 1, hi);
}

static int get_nonneg(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                      double *out, double hi)
{
    return get_range(c, o, path, key, req, out, 0.0, 0, hi);
}

static int get_int(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req, int *out,
                   int lo, int hi)
{
    char p[PATH_LEN];
    double v = *out;
    TRY(get_num(c, o, path, key, req, &v));
    if (!field(o, key))
        return 0;
    path_key(p, path, key);
    if (v != floor(v) || v < lo || v > hi)
        return ld_fail(c, SIM_ESCHEMA, p, "expected a whole number from %d to %d (got %g)", lo, hi,
                       v);
    *out = (int)v;
    return 0;
}

static int get_bool(ld_ctx *c, const cJSON *o, const char *path, const char *key, int *out)
{
    char p[PATH_LEN];
    const cJSON *v = field(o, key);
    if (!v)
        return 0;
    path_key(p, path, key);
    if (!cJSON_IsBool(v))
        return ld_fail(c, SIM_ESCHEMA, p, "expected true or false");
    *out = cJSON_IsTrue(v) ? 1 : 0;
    return 0;
}

/* A vector of three finite numbers; positive makes every component > 0 (box sizes). */
static int get_vec3(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                    vec3 *out, int positive)
{
    char p[PATH_LEN];
    const cJSON *v = field(o, key);
    double x[3];
    path_key(p, path, key);
    if (!v)
        return req ? missing(c, p) : 0;
    if (!cJSON_IsArray(v) || cJSON_GetArraySize(v) != 3)
        return ld_fail(c, SIM_ESCHEMA, p, "expected an array of 3 numbers [x, y, z]");
    for (int i = 0; i < 3; i++) {
        const cJSON *e = cJSON_GetArrayItem(v, i);
        char pi[PATH_LEN];
        path_idx(pi, p, i);
        if (!cJSON_IsNumber(e))
            return ld_fail(c, SIM_ESCHEMA, pi, "expected a number");
        if (!isfinite(e->valuedouble))
            return ld_fail(c, SIM_ESCHEMA, pi, "not a finite number");
        if (fabs(e->valuedouble) > COORD_MAX)
            return ld_fail(c, SIM_ESCHEMA, pi, "%g m is beyond the %g m a site can span",
                           e->valuedouble, COORD_MAX);
        if (positive && !(e->valuedouble > 0))
            return ld_fail(c, SIM_ESCHEMA, pi, "must be > 0 (got %g)", e->valuedouble);
        x[i] = e->valuedouble;
    }
    *out = v3(x[0], x[1], x[2]);
    return 0;
}

static int get_str(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req, char *buf,
                   size_t len)
{
    char p[PATH_LEN];
    const cJSON *v = field(o, key);
    path_key(p, path, key);
    if (!v)
        return req ? missing(c, p) : 0;
    if (!cJSON_IsString(v))
        return ld_fail(c, SIM_ESCHEMA, p, "expected a string");
    if (strlen(v->valuestring) >= len)
        return ld_fail(c, SIM_ELIMIT, p, "longer than %d characters", (int)len - 1);
    sim_strlcpy(buf, v->valuestring, len);
    return 0;
}

/* Ids appear in CSV column names ("C.radius_m"), event part names ("crane/part") and
 * script tokens, so they are restricted to letters, digits, '_' and '-'. */
static int get_id(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req, char *buf)
{
    char p[PATH_LEN];
    TRY(get_str(c, o, path, key, req, buf, SIM_ID_LEN));
    if (!field(o, key))
        return 0;
    path_key(p, path, key);
    if (!buf[0])
        return ld_fail(c, SIM_ESCHEMA, p, "an id cannot be empty");
    for (const char *s = buf; *s; s++) {
        char ch = *s;
        int ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
                 ch == '_' || ch == '-';
        if (!ok)
            return ld_fail(c, SIM_ESCHEMA, p, "id '%s' may only hold letters, digits, '_' and '-'",
                           buf);
    }
    return 0;
}

static int get_enum(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req, int *out,
                    const char *const *names)
{
    char p[PATH_LEN], word[SIM_ID_LEN] = "";
    const cJSON *v = field(o, key);
    path_key(p, path, key);
    if (!v)
        return req ? missing(c, p) : 0;
    if (cJSON_IsString(v))
        for (int i = 0; names[i]; i++)
            if (strcmp(v->valuestring, names[i]) == 0) {
                *out = i;
                return 0;
            }
    {
        char list[160] = "";
        size_t n = 0;
        for (int i = 0; names[i] && n < sizeof list; i++)
            n += (size_t)snprintf(list + n, sizeof list - n, "%s%s", i ? "|" : "", names[i]);
        if (cJSON_IsString(v))
            sim_strlcpy(word, v->valuestring, sizeof word);
        return ld_fail(c, SIM_ESCHEMA, p, "expected one of %s%s%s%s", list,
                       word[0] ? " (got '" : "", word, word[0] ? "')" : "");
    }
}

/* An array of at most max elements; the count is checked before any element, so a limit
 * error is reported as such even when the elements are wrong too. */
static int get_array(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req, int max,
                     const cJSON **arr, int *n)
{
    char p[PATH_LEN];
    const cJSON *v = field(o, key);
    path_key(p, path, key);
    *arr = NULL;
    *n = 0;
    if (!v)
        return req ? missing(c, p) : 0;
    if (!cJSON_IsArray(v))
        return ld_fail(c, SIM_ESCHEMA, p, "expected an array");
    *n = cJSON_GetArraySize(v);
    if (*n > max)
        return ld_fail(c, SIM_ELIMIT, p, "%d entries, at most %d are supported", *n, max);
    *arr = v;
    return 0;
}

/* Optional sub-object: *sub NULL when absent. */
static int get_sub(ld_ctx *c, const cJSON *o, const char *path, const char *key,
                   const char *const *keys, const cJSON **sub, char *subpath)
{
    *sub = field(o, key);
    path_key(subpath, path, key);
    if (!*sub)
        return 0;
    return want_object(c, *sub, subpath, keys);
}

/* ------------------------------------------------------------------------------------------
 * Crane definitions.
 */
static const char *const FAMILY_NAMES[] = {"tower", "crawler", "gantry", "knuckle", "mobile", NULL};
static const char *const AXIS_NAMES[] = {"revolute", "prismatic", "hoist", "rotator", NULL};
static const char *const PART_NAMES[] = {"structure", "counterweight", "cab", "tracks", NULL};
static const char *const ROPE_NAMES[] = {"hoist", "sling", NULL};
static const char *const OBST_NAMES[] = {"structure", "support", NULL};
static const char *const HEAVE_NAMES[] = {"off", "crane", "winch", NULL};

static int is_dh(axis_kind k)
{
    return k == AXIS_REVOLUTE || k == AXIS_PRISMATIC;
}

/* Angles in files are degrees: revolute and rotator axes take min, max, initial, v_max and
 * a_max in degrees (per second, per second squared). */
static double axis_unit(axis_kind k)
{
    return (k == AXIS_REVOLUTE || k == AXIS_ROTATOR) ? DEG : 1.0;
}

/* Per-crane facts the loader needs beyond crane_def while it works. */
typedef struct {
    int n_dh;
    int has_initial[SIM_MAX_AXES]; /* initial value given by the definition or scenario */
} crane_extra;

static int find_axis_id(const crane_def *cd, const char *id)
{
    for (int i = 0; i < cd->n_axes; i++)
        if (strcmp(cd->axes[i].id, id) == 0)
            return i;
    return -1;
}

static int get_frame(ld_ctx *c, const cJSON *o, const char *path, const crane_def *cd, int n_dh,
                     int *frame)
{
    char p[PATH_LEN], id[SIM_ID_LEN] = "";
    TRY(get_str(c, o, path, "frame", 1, id, sizeof id));
    path_key(p, path, "frame");
    if (strcmp(id, "base") == 0) {
        *frame = -1;
        return 0;
    }
    int k = find_axis_id(cd, id);
    if (k < 0)
        return ld_fail(c, SIM_ESCHEMA, p,
                       "no axis '%s' (a frame is 'base' or a revolute or "
                       "prismatic axis id)",
                       id);
    if (k >= n_dh)
        return ld_fail(c, SIM_ESCHEMA, p,
                       "'%s' is a %s axis, not a frame; frames are 'base' or "
                       "a revolute or prismatic axis",
                       id, AXIS_NAMES[cd->axes[k].kind]);
    *frame = k;
    return 0;
}

static int load_axis(ld_ctx *c, const cJSON *o, const char *path, axis_def *ax, int *seen_nondh,
                     int *has_initial)
{
    char p[PATH_LEN], dhp[PATH_LEN];
    int kind = 0;
    const cJSON *dh;
    TRY(want_object(c, o, path, K_AXIS));
    TRY(get_id(c, o, path, "id", 1, ax->id));
    TRY(get_enum(c, o, path, "kind", 1, &kind, AXIS_NAMES));
    ax->kind = (axis_kind)kind;
    path_key(p, path, "kind");
    /* Frame k is the frame after the k-th axis of the array, so the chain must come first. */
    if (is_dh(ax->kind) && *seen_nondh)
        return ld_fail(c, SIM_ESCHEMA, p,
                       "a %s axis after a hoist or rotator axis; list the "
                       "revolute and prismatic axes (the chain) first",
                       AXIS_NAMES[kind]);
    if (!is_dh(ax->kind))
        *seen_nondh = 1;

    TRY(get_sub(c, o, path, "dh", K_DH, &dh, dhp));
    if (is_dh(ax->kind)) {
        double alpha = 0, theta = 0;
        if (!dh)
            return missing(c, dhp);
        TRY(get_num(c, dh, dhp, "a", 0, &ax->a));
        TRY(get_num(c, dh, dhp, "alpha_deg", 0, &alpha));
        TRY(get_num(c, dh, dhp, "d", 0, &ax->d));
        TRY(get_num(c, dh, dhp, "theta_deg", 0, &theta));
        ax->alpha = alpha * DEG;
        ax->theta = theta * DEG;
    } else if (dh) {
        return ld_fail(c, SIM_ESCHEMA, dhp, "dh applies to revolute and prismatic axes only");
    }

    double u = axis_unit(ax->kind), lo = 0, hi = 0, v = 0, a = 0, q0 = 0;
    TRY(get_num(c, o, path, "min", 1, &lo));
    TRY(get_num(c, o, path, "max", 1, &hi));
    path_key(p, path, "max");
    if (!(hi > lo))
        return ld_fail(c, SIM_ESCHEMA, p, "max (%g) must be greater than min (%g)", hi, lo);
    path_key(p, path, "min");
    if (ax->kind == AXIS_HOIST && !(lo > 0))
        return ld_fail(c, SIM_ESCHEMA, p, "a hoist's min is a rope length and must be > 0");
    TRY(get_pos(c, o, path, "v_max", 1, &v, 1e4));
    TRY(get_pos(c, o, path, "a_max", 1, &a, 1e5));
    /* A hoist's initial length comes from the rope it reels (or the scenario); its
     * "initial" in a definition only counts when no rope is reeved on it. */
    *has_initial = field(o, "initial") != NULL && ax->kind != AXIS_HOIST;
    q0 = ax->kind == AXIS_HOIST ? lo : 0.0;
    TRY(get_num(c, o, path, "initial", 0, &q0));
    path_key(p, path, "initial");
    if (q0 < lo || q0 > hi) {
        if (field(o, "initial"))
            return ld_fail(c, SIM_ESCHEMA, p, "%g is outside the limits [%g, %g]", q0, lo, hi);
        return ld_fail(c, SIM_ESCHEMA, p,
                       "missing, and the default 0 is outside the limits "
                       "[%g, %g]",
                       lo, hi);
    }
    ax->q_min = lo * u;
    ax->q_max = hi * u;
    ax->v_max = v * u;
    ax->a_max = a * u;
    ax->q0 = q0 * u;
    ax->moment_sign = ax->kind == AXIS_HOIST ? -1 : 0;
    TRY(get_int(c, o, path, "moment_sign", 0, &ax->moment_sign, -1, 1));
    return 0;
}

static int load_chart(ld_ctx *c, const cJSON *o, const char *path, chart_def *ch)
{
    const cJSON *rows;
    char rp[PATH_LEN];
    int n;
    TRY(want_object(c, o, path, K_CHART));
    TRY(get_id(c, o, path, "id", 1, ch->id));
    TRY(get_array(c, o, path, "rows", 1, SIM_MAX_CHART_ROWS, &rows, &n));
    path_key(rp, path, "rows");
    if (n == 0)
        return ld_fail(c, SIM_ESCHEMA, rp, "a chart needs at least one row");
    for (int i = 0; i < n; i++) {
        const cJSON *row = cJSON_GetArrayItem(rows, i);
        const cJSON *r, *kg;
        char p[PATH_LEN];
        path_idx(p, rp, i);
        if (!cJSON_IsArray(row) || cJSON_GetArraySize(row) != 2)
            return ld_fail(c, SIM_ESCHEMA, p, "expected [radius_m, capacity_kg]");
        r = cJSON_GetArrayItem(row, 0);
        kg = cJSON_GetArrayItem(row, 1);
        if (!cJSON_IsNumber(r) || !cJSON_IsNumber(kg) || !isfinite(r->valuedouble) ||
            !isfinite(kg->valuedouble))
            return ld_fail(c, SIM_ESCHEMA, p,
                           "expected two finite numbers [radius_m, "
                           "capacity_kg]");
        if (!(r->valuedouble > 0) || !(kg->valuedouble > 0) || kg->valuedouble > MASS_MAX)
            return ld_fail(c, SIM_ESCHEMA, p, "radius and capacity must be > 0 (got [%g, %g])",
                           r->valuedouble, kg->valuedouble);
        /* The next-longer-radius rule needs a strictly ascending radius column. */
        if (i > 0 && !(r->valuedouble > ch->radius_m[i - 1]))
            return ld_fail(c, SIM_ESCHEMA, p,
                           "radius %g m is not greater than the row before "
                           "(%g m); radii must ascend",
                           r->valuedouble, ch->radius_m[i - 1]);
        ch->radius_m[i] = r->valuedouble;
        ch->capacity_kg[i] = kg->valuedouble;
    }
    ch->rows = n;
    return 0;
}

static int load_definition(ld_ctx *c, const cJSON *o, const char *path, crane_def *cd,
                           crane_extra *ex)
{
    const cJSON *arr;
    char ap[PATH_LEN], p[PATH_LEN];
    int n, fam = 0, seen_nondh = 0;
    TRY(want_object(c, o, path, K_DEF));
    TRY(get_str(c, o, path, "model", 1, cd->model, sizeof cd->model));
    TRY(get_enum(c, o, path, "family", 1, &fam, FAMILY_NAMES));
    cd->family = (crane_family)fam;
    TRY(get_vec3(c, o, path, "base_offset", 0, &cd->base_offset, 0));

    TRY(get_array(c, o, path, "axes", 1, SIM_MAX_AXES, &arr, &n));
    path_key(ap, path, "axes");
    if (n == 0)
        return ld_fail(c, SIM_ESCHEMA, ap, "a crane needs at least one axis (a hoist)");
    ex->n_dh = 0;
    for (int i = 0; i < n; i++) {
        path_idx(p, ap, i);
        TRY(load_axis(c, cJSON_GetArrayItem(arr, i), p, &cd->axes[i], &seen_nondh,
                      &ex->has_initial[i]));
        for (int j = 0; j < i; j++)
            if (strcmp(cd->axes[j].id, cd->axes[i].id) == 0) {
                path_key(p, p, "id");
                return ld_fail(c, SIM_ESCHEMA, p, "duplicate axis id '%s'", cd->axes[i].id);
            }
        cd->n_axes = i + 1;
        if (is_dh(cd->axes[i].kind))
            ex->n_dh++;
    }

    TRY(get_array(c, o, path, "tips", 1, SIM_MAX_TIPS, &arr, &n));
    path_key(ap, path, "tips");
    if (n == 0)
        return ld_fail(c, SIM_ESCHEMA, ap, "a crane needs at least one tip for its ropes");
    for (int i = 0; i < n; i++) {
        const cJSON *t = cJSON_GetArrayItem(arr, i);
        tip_def *tp = &cd->tips[i];
        path_idx(p, ap, i);
        TRY(want_object(c, t, p, K_TIP));
        TRY(get_id(c, t, p, "id", 1, tp->id));
        TRY(get_frame(c, t, p, cd, ex->n_dh, &tp->frame));
        TRY(get_vec3(c, t, p, "offset", 0, &tp->offset, 0));
        for (int j = 0; j < i; j++)
            if (strcmp(cd->tips[j].id, tp->id) == 0) {
                path_key(p, p, "id");
                return ld_fail(c, SIM_ESCHEMA, p, "duplicate tip id '%s'", tp->id);
            }
        cd->n_tips = i + 1;
    }

    TRY(get_array(c, o, path, "parts", 0, SIM_MAX_PARTS, &arr, &n));
    path_key(ap, path, "parts");
    for (int i = 0; i < n; i++) {
        const cJSON *t = cJSON_GetArrayItem(arr, i);
        part_def *pt = &cd->parts[i];
        vec3 size = v3(0, 0, 0);
        int kind = 0;
        path_idx(p, ap, i);
        TRY(want_object(c, t, p, K_PART));
        TRY(get_id(c, t, p, "id", 1, pt->id));
        TRY(get_enum(c, t, p, "kind", 1, &kind, PART_NAMES));
        pt->kind = (part_kind)kind;
        TRY(get_frame(c, t, p, cd, ex->n_dh, &pt->frame));
        TRY(get_vec3(c, t, p, "center", 1, &pt->center, 0));
        TRY(get_vec3(c, t, p, "size", 1, &size, 1));
        pt->half = v3scale(size, 0.5);
        for (int j = 0; j < i; j++)
            if (strcmp(cd->parts[j].id, pt->id) == 0) {
                path_key(p, p, "id");
                return ld_fail(c, SIM_ESCHEMA, p, "duplicate part id '%s'", pt->id);
            }
        cd->n_parts = i + 1;
    }

    cd->radius_axis = -1;
    if (field(o, "radius_axis")) {
        char id[SIM_ID_LEN] = "";
        TRY(get_str(c, o, path, "radius_axis", 1, id, sizeof id));
        path_key(p, path, "radius_axis");
        int k = find_axis_id(cd, id);
        if (k < 0)
            return ld_fail(c, SIM_ESCHEMA, p, "no axis '%s'", id);
        if (cd->axes[k].kind != AXIS_REVOLUTE)
            return ld_fail(c, SIM_ESCHEMA, p, "'%s' is not a revolute (slewing) axis", id);
        cd->radius_axis = k;
    }

    TRY(get_array(c, o, path, "charts", 0, SIM_MAX_CHARTS, &arr, &n));
    path_key(ap, path, "charts");
    for (int i = 0; i < n; i++) {
        path_idx(p, ap, i);
        TRY(load_chart(c, cJSON_GetArrayItem(arr, i), p, &cd->charts[i]));
        for (int j = 0; j < i; j++)
            if (strcmp(cd->charts[j].id, cd->charts[i].id) == 0) {
                path_key(p, p, "id");
                return ld_fail(c, SIM_ESCHEMA, p, "duplicate chart id '%s'", cd->charts[i].id);
            }
        cd->n_charts = i + 1;
    }
    TRY(get_nonneg(c, o, path, "additional_mass_kg", 0, &cd->additional_mass_kg, MASS_MAX));
    return 0;
}

/* One entry of /cranes. deffile is the file its definition came from, or NULL when it is
 * inline: errors inside the definition name the file where the fix has to be made. */
static int load_crane(ld_ctx *c, const cJSON *o, const char *path, const char *deffile, scenario *s,
                      int ci, crane_extra *ex)
{
    crane_def *cd = &s->cranes[ci];
    const cJSON *def, *axes;
    char p[PATH_LEN];
    double yaw = 0;
    TRY(want_object(c, o, path, K_CRANE));
    TRY(get_id(c, o, path, "id", 1, cd->id));
    def = field(o, "definition");
    path_key(p, path, "definition");
    if (!def)
        return missing(c, p);
    if (!cJSON_IsObject(def))
        return ld_fail(c, SIM_ESCHEMA, p, "expected a path to a crane definition or an object");
    if (deffile) {
        const char *saved = c->file;
        c->file = deffile;
        load_definition(c, def, "", cd, ex);
        c->file = saved;
        TRY(c->rc);
    } else {
        TRY(load_definition(c, def, p, cd, ex));
    }
    TRY(get_vec3(c, o, path, "position", 1, &cd->position, 0));
    TRY(get_num(c, o, path, "yaw_deg", 0, &yaw));
    cd->yaw = yaw * DEG;
    TRY(get_bool(c, o, path, "on_deck", &cd->on_deck));

    /* Initial axis values by axis id, in the axis's unit (degrees or metres). */
    axes = field(o, "axes");
    path_key(p, path, "axes");
    if (axes) {
        if (!cJSON_IsObject(axes))
            return ld_fail(c, SIM_ESCHEMA, p, "expected an object {axis_id: initial value}");
        for (const cJSON *it = axes->child; it; it = it->next) {
            char ip[PATH_LEN];
            path_key(ip, p, it->string);
            int k = find_axis_id(cd, it->string);
            if (k < 0)
                return ld_fail(c, SIM_ESCHEMA, ip, "no axis '%s' on %s", it->string, cd->model);
            for (const cJSON *jt = axes->child; jt != it; jt = jt->next)
                if (strcmp(jt->string, it->string) == 0)
                    return ld_fail(c, SIM_ESCHEMA, ip, "duplicate key '%s'", it->string);
            if (!cJSON_IsNumber(it))
                return ld_fail(c, SIM_ESCHEMA, ip, "expected a number");
            if (!isfinite(it->valuedouble))
                return ld_fail(c, SIM_ESCHEMA, ip, "not a finite number");
            axis_def *ax = &cd->axes[k];
            double u = axis_unit(ax->kind), q = it->valuedouble * u;
            if (q < ax->q_min - 1e-12 || q > ax->q_max + 1e-12)
                return ld_fail(c, SIM_ESCHEMA, ip, "%g is outside the axis limits [%g, %g]",
                               it->valuedouble, ax->q_min / u, ax->q_max / u);
            ax->q0 = q;
            ex->has_initial[k] = 1;
        }
    }

    cd->chart = 0;
    if (field(o, "chart")) {
        char id[SIM_ID_LEN] = "";
        TRY(get_str(c, o, path, "chart", 1, id, sizeof id));
        path_key(p, path, "chart");
        cd->chart = -1;
        for (int i = 0; i < cd->n_charts; i++)
            if (strcmp(cd->charts[i].id, id) == 0)
                cd->chart = i;
        if (cd->chart < 0)
            return ld_fail(c, SIM_ESCHEMA, p, "no chart '%s' in %s", id, cd->model);
    }
    return 0;
}

/* ------------------------------------------------------------------------------------------
 * Bodies, ropes and the rest of the site.
 */
static int ref_crane(ld_ctx *c, const cJSON *o, const char *path, const char *key,
                     const scenario *s, int *out)
{
    char id[SIM_ID_LEN] = "", p[PATH_LEN];
    TRY(get_str(c, o, path, key, 1, id, sizeof id));
    path_key(p, path, key);
    *out = scenario_find_crane(s, id);
    if (*out < 0)
        return ld_fail(c, SIM_ESCHEMA, p, "no crane '%s'", id);
    return 0;
}

static int ref_body(ld_ctx *c, const cJSON *o, const char *path, const char *key, const scenario *s,
                    int *out)
{
    char id[SIM_ID_LEN] = "", p[PATH_LEN];
    TRY(get_str(c, o, path, key, 1, id, sizeof id));
    path_key(p, path, key);
    *out = scenario_find_body(s, id);
    if (*out < 0)
        return ld_fail(c, SIM_ESCHEMA, p, "no hook or load '%s'", id);
    return 0;
}

static int ref_load(ld_ctx *c, const cJSON *o, const char *path, const char *key, const scenario *s,
                    int *out)
{
    char p[PATH_LEN];
    TRY(ref_body(c, o, path, key, s, out));
    path_key(p, path, key);
    if (s->bodies[*out].kind != BODY_LOAD)
        return ld_fail(c, SIM_ESCHEMA, p, "'%s' is a hook block, not a load", s->bodies[*out].id);
    return 0;
}

static int ref_axis(ld_ctx *c, const cJSON *o, const char *path, const char *key,
                    const crane_def *cd, int *out)
{
    char id[SIM_ID_LEN] = "", p[PATH_LEN];
    TRY(get_str(c, o, path, key, 1, id, sizeof id));
    path_key(p, path, key);
    *out = scenario_find_axis(cd, id);
    if (*out < 0)
        return ld_fail(c, SIM_ESCHEMA, p, "no axis '%s' on crane '%s'", id, cd->id);
    return 0;
}

static int load_hook(ld_ctx *c, const cJSON *o, const char *path, scenario *s, body_def *b)
{
    double block = 0, yaw = 0, r = 0.3;
    TRY(want_object(c, o, path, K_HOOK));
    TRY(get_id(c, o, path, "id", 1, b->id));
    b->kind = BODY_HOOK;
    TRY(ref_crane(c, o, path, "crane", s, &b->crane));
    TRY(get_pos(c, o, path, "mass_kg", 1, &block, MASS_MAX));
    TRY(get_nonneg(c, o, path, "rigging_mass_kg", 0, &b->rigging_mass_kg, MASS_MAX));
    b->mass_kg = block + b->rigging_mass_kg;
    TRY(get_pos(c, o, path, "radius_m", 0, &r, 10.0));
    b->half = v3(r, r, r);
    b->inertia = v3(0.4 * block * r * r, 0.4 * block * r * r, 0.4 * block * r * r);
    TRY(get_vec3(c, o, path, "position", 1, &b->position, 0));
    TRY(get_num(c, o, path, "yaw_deg", 0, &yaw));
    b->yaw = yaw * DEG;
    b->drag_cd = 1.0;
    TRY(get_nonneg(c, o, path, "drag_cd", 0, &b->drag_cd, 10.0));
    b->friction = 0.5;
    TRY(get_nonneg(c, o, path, "friction", 0, &b->friction, 5.0));
    b->rotator_axis = -1;
    if (field(o, "rotator")) {
        char p[PATH_LEN];
        const crane_def *cd = &s->cranes[b->crane];
        TRY(ref_axis(c, o, path, "rotator", cd, &b->rotator_axis));
        path_key(p, path, "rotator");
        if (cd->axes[b->rotator_axis].kind != AXIS_ROTATOR)
            return ld_fail(c, SIM_ESCHEMA, p, "'%s' is not a rotator axis",
                           cd->axes[b->rotator_axis].id);
    }
    return 0;
}

static int load_load(ld_ctx *c, const cJSON *o, const char *path, body_def *b)
{
    double yaw = 0;
    vec3 size = v3(0, 0, 0);
    TRY(want_object(c, o, path, K_LOAD));
    TRY(get_id(c, o, path, "id", 1, b->id));
    b->kind = BODY_LOAD;
    b->crane = -1;
    b->rotator_axis = -1;
    TRY(get_pos(c, o, path, "mass_kg", 1, &b->mass_kg, MASS_MAX));
    TRY(get_vec3(c, o, path, "size", 1, &size, 1));
    b->half = v3scale(size, 0.5);
    /* Solid box unless given: a lift engineer's module is rarely uniform, so allow it. */
    b->inertia = v3(b->mass_kg / 12.0 * (size.y * size.y + size.z * size.z),
                    b->mass_kg / 12.0 * (size.x * size.x + size.z * size.z),
                    b->mass_kg / 12.0 * (size.x * size.x + size.y * size.y));
    TRY(get_vec3(c, o, path, "inertia_kg_m2", 0, &b->inertia, 1));
    TRY(get_vec3(c, o, path, "position", 1, &b->position, 0));
    TRY(get_num(c, o, path, "yaw_deg", 0, &yaw));
    b->yaw = yaw * DEG;
    b->drag_cd = 1.2;
    TRY(get_nonneg(c, o, path, "drag_cd", 0, &b->drag_cd, 10.0));
    b->friction = 0.5;
    TRY(get_nonneg(c, o, path, "friction", 0, &b->friction, 5.0));
    return 0;
}

static int load_end(ld_ctx *c, const cJSON *o, const char *path, const scenario *s, rope_end *e)
{
    TRY(want_object(c, o, path, K_END));
    if (field(o, "crane")) {
        char p[PATH_LEN], id[SIM_ID_LEN] = "";
        if (field(o, "body") || field(o, "point"))
            return ld_fail(c, SIM_ESCHEMA, path,
                           "an end is either {crane, tip} or "
                           "{body, point}, not both");
        e->kind = END_TIP;
        TRY(ref_crane(c, o, path, "crane", s, &e->a));
        TRY(get_str(c, o, path, "tip", 1, id, sizeof id));
        path_key(p, path, "tip");
        e->b = -1;
        for (int i = 0; i < s->cranes[e->a].n_tips; i++)
            if (strcmp(s->cranes[e->a].tips[i].id, id) == 0)
                e->b = i;
        if (e->b < 0)
            return ld_fail(c, SIM_ESCHEMA, p, "no tip '%s' on crane '%s'", id, s->cranes[e->a].id);
        e->point = v3(0, 0, 0);
        return 0;
    }
    if (field(o, "body")) {
        if (field(o, "tip"))
            return ld_fail(c, SIM_ESCHEMA, path,
                           "an end is either {crane, tip} or "
                           "{body, point}, not both");
        e->kind = END_BODY;
        TRY(ref_body(c, o, path, "body", s, &e->a));
        e->b = -1;
        e->point = v3(0, 0, 0);
        return get_vec3(c, o, path, "point", 0, &e->point, 0);
    }
    return ld_fail(c, SIM_ESCHEMA, path,
                   "expected {\"crane\": id, \"tip\": id} or "
                   "{\"body\": id, \"point\": [x, y, z]}");
}

/* Rope facts resolved after the geometry is known. */
typedef struct {
    int has_length;
    double k_n_per_m; /* > 0 when the stiffness was given as a spring rate */
} rope_extra;

static int load_rope(ld_ctx *c, const cJSON *o, const char *path, scenario *s, rope_def *r,
                     rope_extra *rx)
{
    char p[PATH_LEN], tp[PATH_LEN], bp[PATH_LEN];
    int kind = 0, n_stiff = 0;
    TRY(want_object(c, o, path, K_ROPE));
    TRY(get_id(c, o, path, "id", 1, r->id));
    TRY(get_enum(c, o, path, "kind", 1, &kind, ROPE_NAMES));
    r->kind = (rope_kind)kind;
    path_key(tp, path, "top");
    path_key(bp, path, "bottom");
    if (!field(o, "top"))
        return missing(c, tp);
    if (!field(o, "bottom"))
        return missing(c, bp);
    TRY(load_end(c, field(o, "top"), tp, s, &r->top));
    TRY(load_end(c, field(o, "bottom"), bp, s, &r->bottom));
    if (r->bottom.kind != END_BODY)
        return ld_fail(c, SIM_ESCHEMA, bp,
                       "the bottom of a rope hangs on a hook or load "
                       "{\"body\": id}");
    if (r->top.kind == END_BODY && r->top.a == r->bottom.a)
        return ld_fail(c, SIM_ESCHEMA, bp, "both ends are on '%s'", s->bodies[r->top.a].id);

    r->crane = r->top.kind == END_TIP ? r->top.a : -1;
    r->hoist_axis = -1;
    path_key(p, path, "hoist");
    if (r->kind == ROPE_HOIST) {
        if (r->top.kind != END_TIP)
            return ld_fail(c, SIM_ESCHEMA, tp, "a hoist rope's top is a crane tip");
        if (!field(o, "hoist"))
            return missing(c, p);
        TRY(ref_axis(c, o, path, "hoist", &s->cranes[r->crane], &r->hoist_axis));
        if (s->cranes[r->crane].axes[r->hoist_axis].kind != AXIS_HOIST)
            return ld_fail(c, SIM_ESCHEMA, p, "'%s' is not a hoist axis",
                           s->cranes[r->crane].axes[r->hoist_axis].id);
    } else if (field(o, "hoist")) {
        return ld_fail(c, SIM_ESCHEMA, p, "only a hoist rope is reeved on a hoist");
    }
    r->falls = 1;
    TRY(get_int(c, o, path, "falls", 0, &r->falls, 1, 64));

    /* Axial stiffness: exactly one of the three ways a lift engineer would state it. */
    n_stiff = (field(o, "diameter_m") != NULL) + (field(o, "ea_n") != NULL) +
              (field(o, "stiffness_n_per_m") != NULL);
    if (n_stiff != 1)
        return ld_fail(c, SIM_ESCHEMA, path,
                       "give exactly one of diameter_m, ea_n and "
                       "stiffness_n_per_m (got %d)",
                       n_stiff);
    if (!field(o, "diameter_m") && (field(o, "modulus_pa") || field(o, "fill_factor"))) {
        path_key(p, path, field(o, "modulus_pa") ? "modulus_pa" : "fill_factor");
        return ld_fail(c, SIM_ESCHEMA, p, "applies only together with diameter_m");
    }
    if (field(o, "diameter_m")) {
        double d = 0, e = 1.0e11, f = 0.58;
        TRY(get_pos(c, o, path, "diameter_m", 1, &d, 1.0));
        TRY(get_pos(c, o, path, "modulus_pa", 0, &e, 1e13));
        TRY(get_range(c, o, path, "fill_factor", 0, &f, 0.0, 1, 1.0));
        /* DNV (seed 003 eq. 18-19): the metallic area is f times the full circle. */
        r->ea_n = e * f * M_PI * d * d / 4.0;
    }
    TRY(get_pos(c, o, path, "ea_n", 0, &r->ea_n, 1e13));
    rx->k_n_per_m = 0;
    TRY(get_pos(c, o, path, "stiffness_n_per_m", 0, &rx->k_n_per_m, 1e12));

    if (field(o, "damping_ratio") && field(o, "damping_ns_per_m"))
        return ld_fail(c, SIM_ESCHEMA, path, "give damping_ratio or damping_ns_per_m, not both");
    r->damping_ratio = 0.05;
    TRY(get_nonneg(c, o, path, "damping_ratio", 0, &r->damping_ratio, 10.0));
    r->damping_ns_per_m = 0;
    TRY(get_nonneg(c, o, path, "damping_ns_per_m", 0, &r->damping_ns_per_m, 1e10));
    if (r->damping_ns_per_m > 0)
        r->damping_ratio = 0;
    rx->has_length = field(o, "length_m") != NULL;
    TRY(get_pos(c, o, path, "length_m", 0, &r->length0, COORD_MAX));
    TRY(get_nonneg(c, o, path, "mbl_n", 0, &r->mbl_n, 1e10));
    return 0;
}

static int load_obstacle(ld_ctx *c, const cJSON *o, const char *path, obstacle_def *ob)
{
    vec3 size = v3(0, 0, 0), at = v3(0, 0, 0);
    double yaw = 0;
    int kind = 0;
    TRY(want_object(c, o, path, K_OBST));
    TRY(get_id(c, o, path, "id", 1, ob->id));
    TRY(get_enum(c, o, path, "kind", 1, &kind, OBST_NAMES));
    ob->kind = (obstacle_kind)kind;
    TRY(get_vec3(c, o, path, "size", 1, &size, 1));
    ob->half = v3scale(size, 0.5);
    if ((field(o, "center") != NULL) == (field(o, "position") != NULL))
        return ld_fail(c, SIM_ESCHEMA, path,
                       "give exactly one of center (box centre) and "
                       "position (centre of the footprint on the ground)");
    if (field(o, "center")) {
        TRY(get_vec3(c, o, path, "center", 1, &ob->center, 0));
    } else {
        /* Buildings and trucks are surveyed by their footprint: stand the box on it. */
        TRY(get_vec3(c, o, path, "position", 1, &at, 0));
        ob->center = v3(at.x, at.y, at.z + ob->half.z);
    }
    TRY(get_num(c, o, path, "yaw_deg", 0, &yaw));
    ob->yaw = yaw * DEG;
    return 0;
}

static int load_target(ld_ctx *c, const cJSON *o, const char *path, const scenario *s,
                       target_def *t)
{
    double yaw = 0, tol_deg = 5.0;
    TRY(want_object(c, o, path, K_TARGET));
    TRY(get_id(c, o, path, "id", 1, t->id));
    TRY(ref_load(c, o, path, "load", s, &t->load));
    TRY(get_vec3(c, o, path, "position", 1, &t->position, 0));
    TRY(get_num(c, o, path, "yaw_deg", 0, &yaw));
    t->yaw = yaw * DEG;
    TRY(get_pos(c, o, path, "tolerance_m", 1, &t->pos_tol_m, 100.0));
    TRY(get_range(c, o, path, "tolerance_deg", 0, &tol_deg, 0.0, 1, 180.0));
    t->yaw_tol_rad = tol_deg * DEG;
    t->settle_s = 1.0;
    TRY(get_nonneg(c, o, path, "settle_s", 0, &t->settle_s, 3600.0));
    return 0;
}

static int load_vantage(ld_ctx *c, const cJSON *o, const char *path, vantage_def *v)
{
    char p[PATH_LEN];
    TRY(want_object(c, o, path, K_VANTAGE));
    TRY(get_id(c, o, path, "id", 1, v->id));
    TRY(get_str(c, o, path, "role", 1, v->role, sizeof v->role));
    TRY(get_vec3(c, o, path, "position", 1, &v->position, 0));
    TRY(get_vec3(c, o, path, "look_at", 1, &v->look_at, 0));
    path_key(p, path, "look_at");
    if (v3len(v3sub(v->look_at, v->position)) < 1e-6)
        return ld_fail(c, SIM_ESCHEMA, p, "look_at is the position itself");
    return 0;
}

static int load_deck(ld_ctx *c, const cJSON *o, const char *path, deck_def *d)
{
    double roll = 0, pitch = 0;
    TRY(want_object(c, o, path, K_DECK));
    d->enabled = 1;
    d->heave_period_s = d->roll_period_s = d->pitch_period_s = 10.0;
    TRY(get_nonneg(c, o, path, "heave_amp_m", 0, &d->heave_amp_m, 20.0));
    TRY(get_pos(c, o, path, "heave_period_s", 0, &d->heave_period_s, 1000.0));
    TRY(get_nonneg(c, o, path, "roll_amp_deg", 0, &roll, 30.0));
    TRY(get_pos(c, o, path, "roll_period_s", 0, &d->roll_period_s, 1000.0));
    TRY(get_nonneg(c, o, path, "pitch_amp_deg", 0, &pitch, 30.0));
    TRY(get_pos(c, o, path, "pitch_period_s", 0, &d->pitch_period_s, 1000.0));
    TRY(get_vec3(c, o, path, "origin", 0, &d->origin, 0));
    d->roll_amp_rad = roll * DEG;
    d->pitch_amp_rad = pitch * DEG;
    return 0;
}

static int load_wind(ld_ctx *c, const cJSON *o, const char *path, wind_def *w)
{
    double dir = 0;
    TRY(want_object(c, o, path, K_WIND));
    TRY(get_nonneg(c, o, path, "speed_mps", 0, &w->speed_mps, 100.0));
    TRY(get_num(c, o, path, "direction_deg", 0, &dir));
    w->direction_rad = dir * DEG;
    TRY(get_nonneg(c, o, path, "gust_amp_mps", 0, &w->gust_amp_mps, 100.0));
    TRY(get_pos(c, o, path, "gust_period_s", 0, &w->gust_period_s, 3600.0));
    TRY(get_pos(c, o, path, "air_density", 0, &w->air_density, 10.0));
    return 0;
}

static int load_profile(ld_ctx *c, const cJSON *o, const char *path, const scenario *s,
                        profile_def *pr)
{
    char p[PATH_LEN];
    TRY(want_object(c, o, path, K_PROFILE));
    pr->enabled = 1;
    TRY(ref_crane(c, o, path, "crane", s, &pr->crane));
    const crane_def *cd = &s->cranes[pr->crane];
    TRY(ref_axis(c, o, path, "axis", cd, &pr->axis));
    const axis_def *ax = &cd->axes[pr->axis];
    double u = axis_unit(ax->kind);
    TRY(get_num(c, o, path, "v_end", 1, &pr->v_end));
    path_key(p, path, "v_end");
    pr->v_end *= u;
    if (fabs(pr->v_end) > ax->v_max * (1 + 1e-12))
        return ld_fail(c, SIM_ESCHEMA, p, "%g exceeds the axis's v_max %g", pr->v_end / u,
                       ax->v_max / u);
    TRY(get_num(c, o, path, "t_mid", 1, &pr->t_mid));
    TRY(get_pos(c, o, path, "tau", 1, &pr->tau, 1e6));
    pr->gain = 100.0 * M_PI; /* seed 002 eq. 3.1.15 */
    TRY(get_pos(c, o, path, "gain", 0, &pr->gain, 1e6));
    return 0;
}

/* ------------------------------------------------------------------------------------------
 * Initial geometry: the loader needs tip positions for default rope lengths. This is the
 * forward kinematics of sim.h (Craig's modified DH) at t = 0, where the deck is level.
 */
static xform crane_frame0(const crane_def *cd, int k)
{
    xform t = xtrans(cd->position), r = xrotz(cd->yaw), b = xtrans(cd->base_offset);
    t = xmul(&t, &r);
    t = xmul(&t, &b);
    for (int i = 0; i <= k && i < cd->n_axes; i++) {
        const axis_def *ax = &cd->axes[i];
        double th = ax->theta + (ax->kind == AXIS_REVOLUTE ? ax->q0 : 0.0);
        double d = ax->d + (ax->kind == AXIS_PRISMATIC ? ax->q0 : 0.0);
        xform rx = xrotx(ax->alpha), tx = xtrans(v3(ax->a, 0, 0)), rz = xrotz(th),
              tz = xtrans(v3(0, 0, d));
        t = xmul(&t, &rx);
        t = xmul(&t, &tx);
        t = xmul(&t, &rz);
        t = xmul(&t, &tz);
    }
    return t;
}

static vec3 end_position0(const scenario *s, const rope_end *e)
{
    if (e->kind == END_TIP) {
        const crane_def *cd = &s->cranes[e->a];
        const tip_def *tp = &cd->tips[e->b];
        xform f = crane_frame0(cd, tp->frame);
        return xapply(&f, tp->offset);
    }
    const body_def *b = &s->bodies[e->a];
    return v3add(b->position, qrot(qyaw(b->yaw), e->point));
}

static int resolve_ropes(ld_ctx *c, scenario *s, crane_extra *ex, const rope_extra *rx)
{
    char p[PATH_LEN], lp[PATH_LEN];
    for (int i = 0; i < s->n_ropes; i++) {
        rope_def *r = &s->ropes[i];
        double geo = v3len(v3sub(end_position0(s, &r->top), end_position0(s, &r->bottom)));
        snprintf(p, sizeof p, "/ropes/%d", i);
        path_key(lp, p, "length_m");
        if (!rx[i].has_length) {
            const axis_def *ax =
                r->kind == ROPE_HOIST ? &s->cranes[r->crane].axes[r->hoist_axis] : NULL;
            if (ax && ex[r->crane].has_initial[r->hoist_axis])
                r->length0 = ax->q0;
            else if (geo < 1e-3)
                return ld_fail(c, SIM_ESCHEMA, p, "its ends coincide at the start; give length_m");
            else
                r->length0 = geo;
        }
        /* The world prestretches a rope to carry its static load; a rope far shorter than
         * the distance between its ends is a typo, not a stretch. */
        if (geo > r->length0 * 1.02 + 0.01)
            return ld_fail(c, SIM_ESCHEMA, rx[i].has_length ? lp : p,
                           "the ends are %.3f m apart at the start but the rope is %.3f m long",
                           geo, r->length0);
        if (rx[i].k_n_per_m > 0)
            r->ea_n = rx[i].k_n_per_m * r->length0; /* k = EA / L at the initial length */
    }
    /* A hoist's initial value is the length of the rope it reels, unless given. */
    for (int i = 0; i < s->n_ropes; i++) {
        rope_def *r = &s->ropes[i];
        if (r->kind != ROPE_HOIST)
            continue;
        axis_def *ax = &s->cranes[r->crane].axes[r->hoist_axis];
        if (!ex[r->crane].has_initial[r->hoist_axis]) {
            ax->q0 = r->length0;
            ex[r->crane].has_initial[r->hoist_axis] = 1;
        }
        if (ax->q0 < ax->q_min || ax->q0 > ax->q_max) {
            snprintf(p, sizeof p, "/ropes/%d", i);
            return ld_fail(c, SIM_ESCHEMA, rx[i].has_length ? lp : p,
                           "initial length %.3f m is outside the limits [%g, %g] m of hoist '%s'",
                           ax->q0, ax->q_min, ax->q_max, ax->id);
        }
    }
    return 0;
}

/* ------------------------------------------------------------------------------------------
 * The whole document.
 */
static int dup_id(ld_ctx *c, const char *arr, int i, int j, const char *id)
{
    char p[PATH_LEN];
    snprintf(p, sizeof p, "%s/%d/id", arr, i);
    return ld_fail(c, SIM_ESCHEMA, p, "duplicate id '%s' (also %s/%d)", id, arr, j);
}

static int load_root(ld_ctx *c, const cJSON *root, char deffile[][PATH_LEN], scenario *s)
{
    const cJSON *arr, *sub;
    char p[PATH_LEN], sp[PATH_LEN];
    int n, n_hooks;
    crane_extra ex[SIM_MAX_CRANES];
    rope_extra rx[SIM_MAX_ROPES];
    memset(ex, 0, sizeof ex);
    memset(rx, 0, sizeof rx);

    TRY(want_object(c, root, "", K_ROOT));
    TRY(get_str(c, root, "", "name", 1, s->name, sizeof s->name));
    TRY(get_str(c, root, "", "description", 0, s->description, sizeof s->description));

    s->dt = 1.0 / 120.0;
    s->gravity = 9.80665;
    s->sway_damping_ratio = 0.002; /* seed 000 eq. 20: 0.2 % Caughey damping */
    s->prestretch = 1;
    TRY(get_sub(c, root, "", "physics", K_PHYSICS, &sub, sp));
    if (sub) {
        TRY(get_range(c, sub, sp, "dt", 0, &s->dt, 0.0, 1, 0.1));
        TRY(get_range(c, sub, sp, "gravity", 0, &s->gravity, 0.0, 1, 100.0));
        TRY(get_range(c, sub, sp, "sway_damping_ratio", 0, &s->sway_damping_ratio, 0.0, 0, 1.0));
        TRY(get_bool(c, sub, sp, "prestretch", &s->prestretch));
    }
    s->ground_friction = 0.6;
    TRY(get_sub(c, root, "", "site", K_SITE, &sub, sp));
    if (sub) {
        TRY(get_range(c, sub, sp, "ground_z", 0, &s->ground_z, -COORD_MAX, 0, COORD_MAX));
        TRY(get_nonneg(c, sub, sp, "ground_friction", 0, &s->ground_friction, 5.0));
    }

    TRY(get_array(c, root, "", "cranes", 1, SIM_MAX_CRANES, &arr, &n));
    if (n == 0)
        return ld_fail(c, SIM_ESCHEMA, "/cranes", "a scenario needs at least one crane");
    for (int i = 0; i < n; i++) {
        path_idx(p, "/cranes", i);
        TRY(load_crane(c, cJSON_GetArrayItem(arr, i), p, deffile[i][0] ? deffile[i] : NULL, s, i,
                       &ex[i]));
        for (int j = 0; j < i; j++)
            if (strcmp(s->cranes[j].id, s->cranes[i].id) == 0)
                return dup_id(c, "/cranes", i, j, s->cranes[i].id);
        s->n_cranes = i + 1;
    }
    s->deck.enabled = 0;
    TRY(get_sub(c, root, "", "deck", K_DECK, &sub, sp));
    if (sub)
        TRY(load_deck(c, sub, sp, &s->deck));
    for (int i = 0; i < s->n_cranes; i++)
        if (s->cranes[i].on_deck && !s->deck.enabled) {
            snprintf(p, sizeof p, "/cranes/%d/on_deck", i);
            return ld_fail(c, SIM_ESCHEMA, p,
                           "the crane stands on a deck but the scenario has "
                           "no /deck");
        }

    TRY(get_array(c, root, "", "hooks", 0, SIM_MAX_BODIES, &arr, &n_hooks));
    for (int i = 0; i < n_hooks; i++) {
        path_idx(p, "/hooks", i);
        TRY(load_hook(c, cJSON_GetArrayItem(arr, i), p, s, &s->bodies[i]));
        s->n_bodies = i + 1;
    }
    TRY(get_array(c, root, "", "loads", 0, SIM_MAX_BODIES, &arr, &n));
    if (n_hooks + n > SIM_MAX_BODIES)
        return ld_fail(c, SIM_ELIMIT, "/loads",
                       "%d hooks and %d loads, at most %d bodies "
                       "together are supported",
                       n_hooks, n, SIM_MAX_BODIES);
    for (int i = 0; i < n; i++) {
        path_idx(p, "/loads", i);
        TRY(load_load(c, cJSON_GetArrayItem(arr, i), p, &s->bodies[n_hooks + i]));
        s->n_bodies = n_hooks + i + 1;
    }

    TRY(get_array(c, root, "", "ropes", 0, SIM_MAX_ROPES, &arr, &n));
    for (int i = 0; i < n; i++) {
        path_idx(p, "/ropes", i);
        TRY(load_rope(c, cJSON_GetArrayItem(arr, i), p, s, &s->ropes[i], &rx[i]));
        for (int j = 0; j < i; j++)
            if (strcmp(s->ropes[j].id, s->ropes[i].id) == 0)
                return dup_id(c, "/ropes", i, j, s->ropes[i].id);
        s->n_ropes = i + 1;
    }

    TRY(get_array(c, root, "", "obstacles", 0, SIM_MAX_OBSTACLES, &arr, &n));
    {
        int i = 0;
        for (const cJSON *it = arr ? arr->child : NULL; it; it = it->next, i++) {
            path_idx(p, "/obstacles", i);
            TRY(load_obstacle(c, it, p, &s->obstacles[i]));
            s->n_obstacles = i + 1;
        }
    }

    TRY(get_array(c, root, "", "targets", 0, SIM_MAX_TARGETS, &arr, &n));
    for (int i = 0; i < n; i++) {
        path_idx(p, "/targets", i);
        TRY(load_target(c, cJSON_GetArrayItem(arr, i), p, s, &s->targets[i]));
        for (int j = 0; j < i; j++)
            if (strcmp(s->targets[j].id, s->targets[i].id) == 0)
                return dup_id(c, "/targets", i, j, s->targets[i].id);
        s->n_targets = i + 1;
    }
    TRY(get_array(c, root, "", "vantage_points", 0, SIM_MAX_VANTAGES, &arr, &n));
    for (int i = 0; i < n; i++) {
        path_idx(p, "/vantage_points", i);
        TRY(load_vantage(c, cJSON_GetArrayItem(arr, i), p, &s->vantages[i]));
        for (int j = 0; j < i; j++)
            if (strcmp(s->vantages[j].id, s->vantages[i].id) == 0)
                return dup_id(c, "/vantage_points", i, j, s->vantages[i].id);
        s->n_vantages = i + 1;
    }

    s->wind.air_density = 1.225;
    s->wind.gust_period_s = 10.0;
    TRY(get_sub(c, root, "", "wind", K_WIND, &sub, sp));
    if (sub)
        TRY(load_wind(c, sub, sp, &s->wind));
    TRY(get_sub(c, root, "", "heave_compensation", K_HEAVE, &sub, sp));
    if (sub) {
        int mode = 0;
        TRY(get_enum(c, sub, sp, "mode", 0, &mode, HEAVE_NAMES));
        s->heave_comp = (heave_comp_mode)mode;
        TRY(get_nonneg(c, sub, sp, "lag_s", 0, &s->winch_comp_lag_s, 10.0));
    }

    TRY(get_array(c, root, "", "profiles", 0, SIM_MAX_AXES, &arr, &n));
    for (int i = 0; i < n; i++) {
        path_idx(p, "/profiles", i);
        TRY(load_profile(c, cJSON_GetArrayItem(arr, i), p, s, &s->profiles[i]));
        for (int j = 0; j < i; j++)
            if (s->profiles[j].crane == s->profiles[i].crane &&
                s->profiles[j].axis == s->profiles[i].axis) {
                path_key(p, p, "axis");
                return ld_fail(c, SIM_ESCHEMA, p, "the axis already has a profile (/profiles/%d)",
                               j);
            }
        s->n_profiles = i + 1;
    }

    TRY(get_sub(c, root, "", "task", K_TASK, &sub, sp));
    if (sub) {
        /* The task lives in the resolved JSON for clients; here it is only checked. */
        char desc[512];
        int load = -1;
        TRY(get_str(c, sub, sp, "description", 0, desc, sizeof desc));
        if (field(sub, "load"))
            TRY(ref_load(c, sub, sp, "load", s, &load));
        if (field(sub, "target")) {
            char id[SIM_ID_LEN] = "";
            int t = -1;
            TRY(get_str(c, sub, sp, "target", 1, id, sizeof id));
            path_key(p, sp, "target");
            for (int i = 0; i < s->n_targets; i++)
                if (strcmp(s->targets[i].id, id) == 0)
                    t = i;
            if (t < 0)
                return ld_fail(c, SIM_ESCHEMA, p, "no target '%s'", id);
            if (load >= 0 && s->targets[t].load != load)
                return ld_fail(c, SIM_ESCHEMA, p, "target '%s' is for load '%s', not '%s'", id,
                               s->bodies[s->targets[t].load].id, s->bodies[load].id);
        }
    }

    /* Bodies and obstacles share one namespace: events name them by their bare ids. */
    for (int i = 0; i < s->n_bodies; i++) {
        int hi = i < n_hooks;
        snprintf(p, sizeof p, "/%s/%d/id", hi ? "hooks" : "loads", hi ? i : i - n_hooks);
        if (strcmp(s->bodies[i].id, "ground") == 0)
            return ld_fail(c, SIM_ESCHEMA, p, "'ground' is reserved");
        for (int j = 0; j < i; j++)
            if (strcmp(s->bodies[j].id, s->bodies[i].id) == 0)
                return ld_fail(c, SIM_ESCHEMA, p, "duplicate id '%s' (also /%s/%d)",
                               s->bodies[i].id, j < n_hooks ? "hooks" : "loads",
                               j < n_hooks ? j : j - n_hooks);
    }
    for (int i = 0; i < s->n_obstacles; i++) {
        snprintf(p, sizeof p, "/obstacles/%d/id", i);
        if (strcmp(s->obstacles[i].id, "ground") == 0)
            return ld_fail(c, SIM_ESCHEMA, p, "'ground' is reserved");
        if (scenario_find_body(s, s->obstacles[i].id) >= 0)
            return ld_fail(c, SIM_ESCHEMA, p, "id '%s' is also a hook or load", s->obstacles[i].id);
    }
    if (s->n_obstacles > 1) {
        /* Sites may carry thousands of boxes: find duplicates by sorting, not pairwise. */
        int *ix = malloc(sizeof(int) * (size_t)s->n_obstacles);
        if (!ix)
            return ld_fail(c, SIM_ENOMEM, "/obstacles", "out of memory");
        for (int i = 0; i < s->n_obstacles; i++)
            ix[i] = i;
        for (int i = 1; i < s->n_obstacles; i++) { /* insertion sort: stable, no callback */
            int v = ix[i], j = i - 1;
            while (j >= 0 && strcmp(s->obstacles[ix[j]].id, s->obstacles[v].id) > 0) {
                ix[j + 1] = ix[j];
                j--;
            }
            ix[j + 1] = v;
        }
        for (int i = 1; i < s->n_obstacles; i++)
            if (strcmp(s->obstacles[ix[i]].id, s->obstacles[ix[i - 1]].id) == 0) {
                int a = ix[i] > ix[i - 1] ? ix[i] : ix[i - 1];
                int b = ix[i] > ix[i - 1] ? ix[i - 1] : ix[i];
                free(ix);
                return dup_id(c, "/obstacles", a, b, s->obstacles[a].id);
            }
        free(ix);
    }

    return resolve_ropes(c, s, ex, rx);
}

/* ------------------------------------------------------------------------------------------
 * Text, files and definitions.
 */

/* Parses a whole text; on failure reports FILE:LINE:COL from cJSON's error position. */
static cJSON *parse_text(ld_ctx *c, const char *text, size_t len)
{
    const char *end = NULL;
    cJSON *doc;
    if (memchr(text, '\0', len)) {
        const char *z = memchr(text, '\0', len);
        ld_fail(c, SIM_EPARSE, "", "NUL byte at byte offset %zu", (size_t)(z - text));
        return NULL;
    }
    doc = cJSON_ParseWithOpts(text, &end, 1);
    if (!doc) {
        size_t off = end ? (size_t)(end - text) : 0, line = 1, col = 1;
        if (off > len)
            off = len;
        for (size_t i = 0; i < off; i++) {
            if (text[i] == '\n') {
                line++;
                col = 1;
            } else {
                col++;
            }
        }
        if (c->rc == 0) {
            c->rc = SIM_EPARSE;
            if (c->err && c->errlen)
                snprintf(c->err, c->errlen, "%s:%zu:%zu: malformed JSON (byte offset %zu%s)",
                         c->file, line, col, off, off >= len ? ", at the end of the text" : "");
        }
    }
    return doc;
}

char *sim_read_file(const char *path, size_t max, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    size_t cap = 4096, n = 0;
    char *buf = malloc(cap);
    int err = buf ? 0 : ENOMEM;
    while (!err) {
        n += fread(buf + n, 1, cap - n - 1, f);
        if (ferror(f))
            err = errno ? errno : EIO;
        else if (n > max)
            err = EFBIG;
        else if (feof(f))
            break;
        else if (n + 1 == cap) {
            char *grown = realloc(buf, cap * 2);
            if (grown) {
                buf = grown;
                cap *= 2;
            } else {
                err = ENOMEM;
            }
        }
    }
    fclose(f);
    if (err) {
        free(buf);
        errno = err;
        return NULL;
    }
    buf[n] = '\0';
    *len = n;
    return buf;
}

/* sim_read_file() with the loader's messages. */
static char *read_file(ld_ctx *c, const char *path, const char *jpath, size_t *len)
{
    char *buf = sim_read_file(path, SIM_FILE_MAX, len);
    if (buf)
        return buf;
    if (errno == EFBIG)
        ld_fail(c, SIM_ELIMIT, jpath, "'%s' is larger than %u bytes", path, SIM_FILE_MAX);
    else if (errno == ENOMEM)
        ld_fail(c, SIM_ENOMEM, jpath, "out of memory reading '%s'", path);
    else
        ld_fail(c, SIM_EIO, jpath, "cannot open '%s': %s", path, strerror(errno));
    return NULL;
}

/* Replaces every "definition": "path" under /cranes by the parsed file, remembering the
 * file name per crane for messages. Definitions already inline are left alone. */
static int resolve_definitions(ld_ctx *c, cJSON *root, const char *base_dir,
                               char deffile[][PATH_LEN])
{
    cJSON *cranes = cJSON_GetObjectItemCaseSensitive(root, "cranes");
    int i = 0;
    if (!cJSON_IsArray(cranes))
        return 0; /* validation reports it */
    if (cJSON_GetArraySize(cranes) > SIM_MAX_CRANES)
        return ld_fail(c, SIM_ELIMIT, "/cranes", "%d entries, at most %d are supported",
                       cJSON_GetArraySize(cranes), SIM_MAX_CRANES);
    for (cJSON *cr = cranes->child; cr; cr = cr->next, i++) {
        cJSON *def = cJSON_GetObjectItemCaseSensitive(cr, "definition");
        char jp[PATH_LEN], file[PATH_LEN];
        size_t len = 0;
        if (!cJSON_IsString(def))
            continue;
        snprintf(jp, sizeof jp, "/cranes/%d/definition", i);
        if (!def->valuestring[0])
            return ld_fail(c, SIM_ESCHEMA, jp, "empty path");
        if (def->valuestring[0] == '/' || !base_dir || !base_dir[0])
            snprintf(file, sizeof file, "%s", def->valuestring);
        else
            snprintf(file, sizeof file, "%s/%s", base_dir, def->valuestring);
        if (strlen(base_dir ? base_dir : "") + strlen(def->valuestring) + 2 > sizeof file)
            return ld_fail(c, SIM_ELIMIT, jp, "path too long");
        char *text = read_file(c, file, jp, &len);
        if (!text)
            return c->rc;
        const char *saved = c->file;
        c->file = file;
        cJSON *doc = parse_text(c, text, len);
        c->file = saved;
        free(text);
        if (!doc)
            return c->rc;
        if (!cJSON_ReplaceItemInObjectCaseSensitive(cr, "definition", doc)) {
            cJSON_Delete(doc);
            return ld_fail(c, SIM_ENOMEM, jp, "out of memory");
        }
        sim_strlcpy(deffile[i], file, PATH_LEN);
    }
    return 0;
}

/* Applies one "JSONPATH=VALUE" override to the resolved document. */
static int apply_override(ld_ctx *c, cJSON *root, const char *ov)
{
    const char *eq = strchr(ov, '=');
    char ptr[PATH_LEN], at[PATH_LEN] = "";
    cJSON *node = root, *val;
    size_t plen;
    if (!eq || ov[0] != '/')
        return ld_fail(c, SIM_EINVAL, "", "override '%s': expected /json/path=VALUE", ov);
    plen = (size_t)(eq - ov);
    if (plen >= sizeof ptr)
        return ld_fail(c, SIM_EINVAL, "", "override '%s': path too long", ov);
    memcpy(ptr, ov, plen);
    ptr[plen] = '\0';

    /* VALUE is JSON; a bare word that is not JSON is a string (a chart id, a mode). */
    val = cJSON_ParseWithOpts(eq + 1, NULL, 1);
    if (!val)
        val = cJSON_CreateString(eq + 1);
    if (!val)
        return ld_fail(c, SIM_ENOMEM, "", "out of memory");

    char *tok = ptr + 1;
    for (;;) {
        char *slash = strchr(tok, '/');
        char key[PATH_LEN];
        size_t k = 0;
        int last = slash == NULL;
        if (slash)
            *slash = '\0';
        for (const char *t = tok; *t && k + 1 < sizeof key; t++) { /* RFC 6901 unescape */
            if (t[0] == '~' && t[1] == '1') {
                key[k++] = '/';
                t++;
            } else if (t[0] == '~' && t[1] == '0') {
                key[k++] = '~';
                t++;
            } else {
                key[k++] = *t;
            }
        }
        key[k] = '\0';
        char here[PATH_LEN];
        path_key(here, at, key);

        if (cJSON_IsArray(node)) {
            char *e = NULL;
            long idx = strtol(key, &e, 10);
            int n = cJSON_GetArraySize(node);
            if (!key[0] || *e || idx < 0 || idx >= n || (key[0] == '0' && key[1])) {
                cJSON_Delete(val);
                return ld_fail(c, SIM_ESCHEMA, here,
                               "override '%s': no element '%s' (the "
                               "array has %d)",
                               ov, key, n);
            }
            if (last) {
                cJSON_ReplaceItemInArray(node, (int)idx, val);
                return 0;
            }
            node = cJSON_GetArrayItem(node, (int)idx);
        } else if (cJSON_IsObject(node)) {
            cJSON *child = cJSON_GetObjectItemCaseSensitive(node, key);
            if (!child && !key_known_anywhere(key)) {
                cJSON_Delete(val);
                return ld_fail(c, SIM_ESCHEMA, here, "override '%s': unknown key '%s'", ov, key);
            }
            if (last) {
                if (child)
                    cJSON_ReplaceItemInObjectCaseSensitive(node, key, val);
                else
                    cJSON_AddItemToObject(node, key, val);
                return 0;
            }
            if (!child) {
                child = cJSON_AddObjectToObject(node, key);
                if (!child) {
                    cJSON_Delete(val);
                    return ld_fail(c, SIM_ENOMEM, here, "out of memory");
                }
            }
            node = child;
        } else {
            cJSON_Delete(val);
            return ld_fail(c, SIM_ESCHEMA, at[0] ? at : "/",
                           "override '%s': not an object or array", ov);
        }
        sim_strlcpy(at, here, sizeof at);
        tok = slash + 1;
    }
}

int scenario_load_string(scenario *out, const char *text, size_t len, const char *name,
                         const char *base_dir, const char *const *overrides, int n_overrides,
                         char **resolved_json, char *err, size_t errlen)
{
    char local_err[8];
    ld_ctx ctx = {name ? name : "scenario", err ? err : local_err, err ? errlen : sizeof local_err,
                  0};
    ld_ctx *c = &ctx;
    char deffile[SIM_MAX_CRANES][PATH_LEN];
    char *buf = NULL;
    cJSON *root = NULL;
    scenario *s = NULL;

    if (c->errlen)
        c->err[0] = '\0';
    if (resolved_json)
        *resolved_json = NULL;
    if (!out || !text || n_overrides < 0 || (n_overrides > 0 && !overrides))
        return ld_fail(c, SIM_EINVAL, "", "invalid argument");
    memset(deffile, 0, sizeof deffile);

    /* cJSON wants a terminated text; the caller's may not be. */
    buf = malloc(len + 1);
    s = calloc(1, sizeof *s);
    if (!buf || !s) {
        free(buf);
        free(s);
        return ld_fail(c, SIM_ENOMEM, "", "out of memory");
    }
    memcpy(buf, text, len);
    buf[len] = '\0';
    root = parse_text(c, buf, len);
    free(buf);
    if (!root)
        goto done;

    if (resolve_definitions(c, root, base_dir, deffile) != 0)
        goto done;
    for (int i = 0; i < n_overrides; i++) {
        if (!overrides[i]) {
            ld_fail(c, SIM_EINVAL, "", "override %d is NULL", i);
            goto done;
        }
        if (apply_override(c, root, overrides[i]) != 0)
            goto done;
    }
    /* An override may have swapped a definition for another file. */
    if (resolve_definitions(c, root, base_dir, deffile) != 0)
        goto done;
    if (load_root(c, root, deffile, s) != 0)
        goto done;
    if (resolved_json) {
        *resolved_json = cJSON_PrintUnformatted(root);
        if (!*resolved_json) {
            ld_fail(c, SIM_ENOMEM, "", "out of memory printing the resolved scenario");
            goto done;
        }
    }
    memcpy(out, s, sizeof *s);

done:
    cJSON_Delete(root);
    free(s);
    return c->rc;
}

int scenario_load_file(scenario *out, const char *path, const char *const *overrides,
                       int n_overrides, char **resolved_json, char *err, size_t errlen)
{
    char local_err[8], dir[PATH_LEN];
    ld_ctx ctx = {path ? path : "scenario", err ? err : local_err, err ? errlen : sizeof local_err,
                  0};
    size_t len = 0;
    char *text;
    int rc;
    if (ctx.errlen)
        ctx.err[0] = '\0';
    if (resolved_json)
        *resolved_json = NULL;
    if (!out || !path)
        return ld_fail(&ctx, SIM_EINVAL, "", "invalid argument");
    if (strlen(path) >= sizeof dir)
        return ld_fail(&ctx, SIM_ELIMIT, "", "path longer than %d characters", PATH_LEN - 1);
    text = read_file(&ctx, path, "", &len);
    if (!text)
        return ctx.rc;
    /* Definitions are found relative to the scenario's own folder. */
    sim_strlcpy(dir, path, sizeof dir);
    char *slash = strrchr(dir, '/');
    if (slash == dir)
        dir[1] = '\0';
    else if (slash)
        *slash = '\0';
    else
        sim_strlcpy(dir, ".", sizeof dir);
    rc = scenario_load_string(out, text, len, path, dir, overrides, n_overrides, resolved_json, err,
                              errlen);
    free(text);
    return rc;
}

/* ------------------------------------------------------------------------------------------
 * Look-ups.
 */
int scenario_find_crane(const scenario *s, const char *id)
{
    for (int i = 0; s && id && i < s->n_cranes; i++)
        if (strcmp(s->cranes[i].id, id) == 0)
            return i;
    return -1;
}

int scenario_find_body(const scenario *s, const char *id)
{
    for (int i = 0; s && id && i < s->n_bodies; i++)
        if (strcmp(s->bodies[i].id, id) == 0)
            return i;
    return -1;
}

int scenario_find_rope(const scenario *s, const char *id)
{
    for (int i = 0; s && id && i < s->n_ropes; i++)
        if (strcmp(s->ropes[i].id, id) == 0)
            return i;
    return -1;
}

int scenario_find_axis(const crane_def *c, const char *id)
{
    return c && id ? find_axis_id(c, id) : -1;
}
