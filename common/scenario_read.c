/*
 * scenario_read.c: reading typed values out of the parsed JSON. Each reader checks one
 * field (type, range, finiteness, id syntax, array size) and on failure records
 * "FILE: /json/path: what is wrong" with the field's JSON pointer. The format is strict:
 * every object kind has its list of known keys here, an unknown key is an error with the
 * nearest known one suggested ("did you mean 'length_m'?"), and so is a key given twice.
 * The lists also tell an override which keys it may create. References by id (a hook's
 * crane, a rope's body) resolve against what is already loaded.
 */
#include "scenario_local.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

/* Records the first error only: later ones are usually consequences of it. */
int scenario_read_fail(ld_ctx *c, int code, const char *path, const char *fmt, ...)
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
 * built in a local buffer, so out may be base itself (scenario_read_path_key(p, p, "id")
 * extends p). */
void scenario_read_path_key(char *out, const char *base, const char *key)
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

/* The pointer of an array element; out may be base itself. */
void scenario_read_path_idx(char *out, const char *base, int i)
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
                                     "assessment",     "conditions",
                                     "notes",          NULL};
static const char *const K_PHYSICS[] = {"dt",         "gravity", "sway_damping_ratio",
                                        "prestretch", "notes",   NULL};
static const char *const K_SITE[] = {"ground_z", "ground_friction", "notes", NULL};
static const char *const K_CRANE[] = {"id",    "definition", "position", "yaw_deg", "axes",
                                      "chart", "on_deck",    "notes",    NULL};
static const char *const K_DEF[] = {
    "model",       "family", "base_offset",        "axes",  "tips", "parts",
    "radius_axis", "charts", "additional_mass_kg", "notes", NULL};
static const char *const K_AXIS[] = {"id",      "kind",        "dh",         "min",
                                     "max",     "v_max",       "v_max_fast", "a_max",
                                     "initial", "moment_sign", "notes",      NULL};
static const char *const K_DH[] = {"a", "alpha_deg", "d", "theta_deg", "notes", NULL};
static const char *const K_TIP[] = {"id", "frame", "offset", "notes", NULL};
static const char *const K_PART[] = {"id", "kind", "frame", "center", "size", "notes", NULL};
static const char *const K_CHART[] = {"id", "rows", "notes", NULL};
static const char *const K_HOOK[] = {
    "id",       "crane",   "mass_kg", "rigging_mass_kg",   "radius_m",
    "position", "yaw_deg", "rotator", "rotator_torque_nm", "drag_cd",
    "friction", "notes",   NULL};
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
                                     "rigging",
                                     "notes",
                                     NULL};
static const char *const K_END[] = {"crane", "tip", "body", "point", "notes", NULL};
static const char *const K_OBST[] = {"id",      "kind",    "center", "position", "size",
                                     "yaw_deg", "on_deck", "notes",  NULL};
static const char *const K_TARGET[] = {"id",       "load",    "position",
                                       "yaw_deg",  "tolerance_m", "tolerance_deg",
                                       "settle_s", "on_deck", "notes",
                                       NULL};
static const char *const K_VANTAGE[] = {"id", "role", "position", "look_at", "notes", NULL};
static const char *const K_DECK[] = {"heave_amp_m",   "heave_period_s", "roll_amp_deg",
                                     "roll_period_s", "pitch_amp_deg",  "pitch_period_s",
                                     "origin",        "notes",          NULL};
static const char *const K_WIND[] = {"speed_mps",
                                     "direction_deg",
                                     "gust_amp_mps",
                                     "gust_period_s",
                                     "air_density",
                                     "turbulence_sigma_mps",
                                     "turbulence_length_m",
                                     "turbulence_seed",
                                     "gust_start_s",
                                     "gust_rise_s",
                                     "gust_peak_mps",
                                     "gust_duration_s",
                                     "notes",
                                     NULL};
static const char *const K_HEAVE[] = {"mode", "lag_s", "notes", NULL};
static const char *const K_PROFILE[] = {"crane", "axis", "v_end", "t_mid",
                                        "tau",   "gain", "notes", NULL};
static const char *const K_TASK[] = {"description", "load", "target", "notes", NULL};

static const char *const *const K_ALL[KEYS__COUNT] = {
    [KEYS_ROOT] = K_ROOT,     [KEYS_PHYSICS] = K_PHYSICS, [KEYS_SITE] = K_SITE,
    [KEYS_CRANE] = K_CRANE,   [KEYS_DEF] = K_DEF,         [KEYS_AXIS] = K_AXIS,
    [KEYS_DH] = K_DH,         [KEYS_TIP] = K_TIP,         [KEYS_PART] = K_PART,
    [KEYS_CHART] = K_CHART,   [KEYS_HOOK] = K_HOOK,       [KEYS_LOAD] = K_LOAD,
    [KEYS_ROPE] = K_ROPE,     [KEYS_END] = K_END,         [KEYS_OBST] = K_OBST,
    [KEYS_TARGET] = K_TARGET, [KEYS_VANTAGE] = K_VANTAGE, [KEYS_DECK] = K_DECK,
    [KEYS_WIND] = K_WIND,     [KEYS_HEAVE] = K_HEAVE,     [KEYS_PROFILE] = K_PROFILE,
    [KEYS_TASK] = K_TASK};

static int key_in(const char *key, const char *const *keys)
{
    for (; *keys; keys++)
        if (strcmp(key, *keys) == 0)
            return 1;
    return 0;
}

int scenario_read_key_known(const char *key)
{
    for (int k = 0; k < KEYS__COUNT; k++)
        if (key_in(key, K_ALL[k]))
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
int scenario_read_object(ld_ctx *c, const cJSON *o, const char *path, scenario_keys kind)
{
    const char *const *keys = K_ALL[kind];
    if (!cJSON_IsObject(o))
        return scenario_read_fail(c, SIM_ESCHEMA, path, "expected an object");
    for (const cJSON *it = o->child; it; it = it->next) {
        char p[PATH_LEN];
        scenario_read_path_key(p, path, it->string ? it->string : "");
        if (!key_in(it->string ? it->string : "", keys)) {
            const char *near = closest_key(it->string ? it->string : "", keys);
            return scenario_read_fail(c, SIM_ESCHEMA, p, "unknown key '%s'%s%s%s",
                                      it->string ? it->string : "", near ? " (did you mean '" : "",
                                      near ? near : "", near ? "'?)" : "");
        }
        /* cJSON keeps duplicate keys; a second value silently ignored is a lost edit. */
        for (const cJSON *jt = o->child; jt != it; jt = jt->next)
            if (strcmp(jt->string, it->string) == 0)
                return scenario_read_fail(c, SIM_ESCHEMA, p, "duplicate key '%s'", it->string);
    }
    return 0;
}

int scenario_read_missing(ld_ctx *c, const char *path)
{
    return scenario_read_fail(c, SIM_ESCHEMA, path, "missing required field");
}

/* Every reader starts here: o[key] into *v and its path into p. 1 when it is given and
 * is(*v) (is NULL: of any type); 0 when it is absent and optional (the caller keeps its
 * default); else the error, negative as every SIM_E* code is: a missing required field, or
 * "expected WHAT". */
static int lookup(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req, char *p,
                  const cJSON **v, cJSON_bool (*is)(const cJSON *), const char *what)
{
    *v = scenario_read_field(o, key);
    scenario_read_path_key(p, path, key);
    if (!*v)
        return req ? scenario_read_missing(c, p) : 0;
    if (is && !is(*v))
        return scenario_read_fail(c, SIM_ESCHEMA, p, "expected %s", what);
    return 1;
}

/* The readers that check a number further: the number o[key] into *v (left as it is when
 * absent) and its path into p, returning as lookup() does. */
static int lookup_num(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                      char *p, double *v)
{
    TRY(scenario_read_num(c, o, path, key, req, v));
    scenario_read_path_key(p, path, key);
    return scenario_read_field(o, key) != NULL;
}

int scenario_read_num(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                      double *out)
{
    char p[PATH_LEN];
    const cJSON *v;
    int given = lookup(c, o, path, key, req, p, &v, cJSON_IsNumber, "a number");
    if (given != 1)
        return given;
    if (!isfinite(v->valuedouble))
        return scenario_read_fail(c, SIM_ESCHEMA, p, "not a finite number");
    *out = v->valuedouble;
    return 0;
}

int scenario_read_range(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                        double *out, double lo, int lo_open, double hi)
{
    char p[PATH_LEN];
    double v = *out;
    int given = lookup_num(c, o, path, key, req, p, &v);
    if (given != 1)
        return given;
    if (lo_open && !(v > lo)) {
        if (lo == 0)
            return scenario_read_fail(c, SIM_ESCHEMA, p, "must be > 0 (got %g)", v);
        return scenario_read_fail(c, SIM_ESCHEMA, p, "must be > %g (got %g)", lo, v);
    }
    if (v < lo || v > hi)
        return scenario_read_fail(c, SIM_ESCHEMA, p, "must be between %g and %g (got %g)", lo, hi,
                                  v);
    *out = v;
    return 0;
}

int scenario_read_pos(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                      double *out, double hi)
{
    return scenario_read_range(c, o, path, key, req, out, 0.0, 1, hi);
}

int scenario_read_nonneg(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                         double *out, double hi)
{
    return scenario_read_range(c, o, path, key, req, out, 0.0, 0, hi);
}

int scenario_read_int(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                      int *out, int lo, int hi)
{
    char p[PATH_LEN];
    double v = *out;
    int given = lookup_num(c, o, path, key, req, p, &v);
    if (given != 1)
        return given;
    if (v != floor(v) || v < lo || v > hi)
        return scenario_read_fail(c, SIM_ESCHEMA, p,
                                  "expected a whole number from %d to %d (got %g)", lo, hi, v);
    *out = (int)v;
    return 0;
}

int scenario_read_bool(ld_ctx *c, const cJSON *o, const char *path, const char *key, int *out)
{
    char p[PATH_LEN];
    const cJSON *v;
    int given = lookup(c, o, path, key, 0, p, &v, cJSON_IsBool, "true or false");
    if (given != 1)
        return given;
    *out = cJSON_IsTrue(v) ? 1 : 0;
    return 0;
}

int scenario_read_vec3(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                       vec3 *out, int positive)
{
    char p[PATH_LEN];
    const cJSON *v;
    double x[3];
    int given = lookup(c, o, path, key, req, p, &v, NULL, NULL);
    if (given != 1)
        return given;
    if (!cJSON_IsArray(v) || cJSON_GetArraySize(v) != 3)
        return scenario_read_fail(c, SIM_ESCHEMA, p, "expected an array of 3 numbers [x, y, z]");
    for (int i = 0; i < 3; i++) {
        const cJSON *e = cJSON_GetArrayItem(v, i);
        char pi[PATH_LEN];
        scenario_read_path_idx(pi, p, i);
        if (!cJSON_IsNumber(e))
            return scenario_read_fail(c, SIM_ESCHEMA, pi, "expected a number");
        if (!isfinite(e->valuedouble))
            return scenario_read_fail(c, SIM_ESCHEMA, pi, "not a finite number");
        if (fabs(e->valuedouble) > COORD_MAX)
            return scenario_read_fail(c, SIM_ESCHEMA, pi, "%g m is beyond the %g m a site can span",
                                      e->valuedouble, COORD_MAX);
        if (positive && !(e->valuedouble > 0))
            return scenario_read_fail(c, SIM_ESCHEMA, pi, "must be > 0 (got %g)", e->valuedouble);
        x[i] = e->valuedouble;
    }
    *out = v3(x[0], x[1], x[2]);
    return 0;
}

int scenario_read_str(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                      char *buf, size_t len)
{
    char p[PATH_LEN];
    const cJSON *v;
    int given = lookup(c, o, path, key, req, p, &v, cJSON_IsString, "a string");
    if (given != 1)
        return given;
    if (strlen(v->valuestring) >= len)
        return scenario_read_fail(c, SIM_ELIMIT, p, "longer than %d characters", (int)len - 1);
    sim_strlcpy(buf, v->valuestring, len);
    return 0;
}

/* Ids appear in CSV column names ("C.radius_m"), event part names ("crane/part") and
 * script tokens, so they are restricted to letters, digits, '_' and '-'. */
int scenario_read_id(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                     char *buf)
{
    char p[PATH_LEN];
    TRY(scenario_read_str(c, o, path, key, req, buf, SIM_ID_LEN));
    if (!scenario_read_field(o, key))
        return 0;
    scenario_read_path_key(p, path, key);
    if (!buf[0])
        return scenario_read_fail(c, SIM_ESCHEMA, p, "an id cannot be empty");
    for (const char *s = buf; *s; s++) {
        char ch = *s;
        int ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
                 ch == '_' || ch == '-';
        if (!ok)
            return scenario_read_fail(c, SIM_ESCHEMA, p,
                                      "id '%s' may only hold letters, digits, '_' and '-'", buf);
    }
    return 0;
}

int scenario_read_enum(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                       int *out, const char *const *names)
{
    char p[PATH_LEN], word[SIM_ID_LEN] = "";
    const cJSON *v;
    int given = lookup(c, o, path, key, req, p, &v, NULL, NULL);
    if (given != 1)
        return given;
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
        return scenario_read_fail(c, SIM_ESCHEMA, p, "expected one of %s%s%s%s", list,
                                  word[0] ? " (got '" : "", word, word[0] ? "')" : "");
    }
}

int scenario_read_array(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                        int max, const cJSON **arr, int *n)
{
    char p[PATH_LEN];
    const cJSON *v;
    *arr = NULL;
    *n = 0;
    int given = lookup(c, o, path, key, req, p, &v, cJSON_IsArray, "an array");
    if (given != 1)
        return given;
    *n = cJSON_GetArraySize(v);
    if (*n > max)
        return scenario_read_fail(c, SIM_ELIMIT, p, "%d entries, at most %d are supported", *n,
                                  max);
    *arr = v;
    return 0;
}

int scenario_read_section(ld_ctx *c, const cJSON *root, const char *key, int max,
                          scenario_read_entry_fn read, scenario *s, void *extra, int *n)
{
    const cJSON *arr;
    char base[PATH_LEN];
    int count;
    TRY(scenario_read_array(c, root, "", key, 0, max, &arr, &count));
    scenario_read_path_key(base, "", key);
    return scenario_read_entries(c, arr, base, read, s, extra, n);
}

int scenario_read_entries(ld_ctx *c, const cJSON *arr, const char *base,
                          scenario_read_entry_fn read, scenario *s, void *extra, int *n)
{
    char p[PATH_LEN];
    int i = 0;
    /* By the entries' links: cJSON_GetArrayItem() walks from the first entry on every call,
     * and a site may hold thousands of obstacles. */
    for (const cJSON *it = arr ? arr->child : NULL; it; it = it->next, i++) {
        scenario_read_path_idx(p, base, i);
        TRY(read(c, it, p, s, i, extra));
        (*n)++;
    }
    return 0;
}

int scenario_read_sub(ld_ctx *c, const cJSON *o, const char *path, const char *key,
                      scenario_keys kind, const cJSON **sub, char *subpath)
{
    *sub = scenario_read_field(o, key);
    scenario_read_path_key(subpath, path, key);
    if (!*sub)
        return 0;
    return scenario_read_object(c, *sub, subpath, kind);
}

/* ------------------------------------------------------------------------------------------
 * References by id and duplicate ids.
 */
/* The finders as read_ref() calls them. */
static int find_crane(const void *s, const char *id)
{
    return scenario_find_crane(s, id);
}

static int find_body(const void *s, const char *id)
{
    return scenario_find_body(s, id);
}

static int find_axis(const void *cd, const char *id)
{
    return scenario_find_axis(cd, id);
}

/* Reads the required id at key and resolves it with find(where, id) into *out; an id that
 * resolves to nothing is "no NOUN 'ID'SUFFIX" at the key's path. */
static int read_ref(ld_ctx *c, const cJSON *o, const char *path, const char *key,
                    int (*find)(const void *where, const char *id), const void *where,
                    const char *noun, const char *suffix, int *out)
{
    char id[SIM_ID_LEN] = "", p[PATH_LEN];
    TRY(scenario_read_str(c, o, path, key, 1, id, sizeof id));
    scenario_read_path_key(p, path, key);
    *out = find(where, id);
    if (*out < 0)
        return scenario_read_fail(c, SIM_ESCHEMA, p, "no %s '%s'%s", noun, id, suffix);
    return 0;
}

int scenario_read_crane_ref(ld_ctx *c, const cJSON *o, const char *path, const char *key,
                            const scenario *s, int *out)
{
    return read_ref(c, o, path, key, find_crane, s, "crane", "", out);
}

int scenario_read_body_ref(ld_ctx *c, const cJSON *o, const char *path, const char *key,
                           const scenario *s, int *out)
{
    return read_ref(c, o, path, key, find_body, s, "hook or load", "", out);
}

int scenario_read_load_ref(ld_ctx *c, const cJSON *o, const char *path, const char *key,
                           const scenario *s, int *out)
{
    char p[PATH_LEN];
    TRY(scenario_read_body_ref(c, o, path, key, s, out));
    scenario_read_path_key(p, path, key);
    if (s->bodies[*out].kind != BODY_LOAD)
        return scenario_read_fail(c, SIM_ESCHEMA, p, "'%s' is a hook block, not a load",
                                  s->bodies[*out].id);
    return 0;
}

int scenario_read_axis_ref(ld_ctx *c, const cJSON *o, const char *path, const char *key,
                           const crane_def *cd, int *out)
{
    char on[SIM_ID_LEN + 16];
    snprintf(on, sizeof on, " on crane '%s'", cd->id);
    return read_ref(c, o, path, key, find_axis, cd, "axis", on, out);
}

int scenario_read_dup_id(ld_ctx *c, const char *arr, int i, int j, const char *id)
{
    char p[PATH_LEN];
    snprintf(p, sizeof p, "%s/%d/id", arr, i);
    return scenario_read_fail(c, SIM_ESCHEMA, p, "duplicate id '%s' (also %s/%d)", id, arr, j);
}

int scenario_read_unique_id(ld_ctx *c, const char *arr, const char *id0, size_t stride, int i)
{
    const char *id = id0 + (size_t)i * stride;
    for (int j = 0; j < i; j++)
        if (strcmp(id0 + (size_t)j * stride, id) == 0)
            return scenario_read_dup_id(c, arr, i, j, id);
    return 0;
}
