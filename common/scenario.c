/*
 * scenario.c: the scenario loader's entry points and the whole document. Reads a scenario
 * JSON text or file, inlines the crane definition files it references, applies "--set"
 * overrides to the resolved document, then reads it section by section into the fixed-size
 * scenario struct of sim.h (scenario_read.c, scenario_crane.c, scenario_site.c) and checks
 * the result against physics (scenario_check.c). Internals: scenario_local.h.
 *
 * The format is documented field by field in docs/scenario-format.md; keep the two in
 * step. Errors are "FILE: /json/path: what is wrong" (parse errors "FILE:LINE:COL: ..."),
 * and the first error wins.
 */
#include "scenario_local.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const HEAVE_NAMES[] = {"off", "crane", "winch", NULL};

static int load_wind(ld_ctx *c, const cJSON *o, const char *path, wind_def *w)
{
    double dir = 0;
    TRY(scenario_read_object(c, o, path, KEYS_WIND));
    TRY(scenario_read_nonneg(c, o, path, "speed_mps", 0, &w->speed_mps, 100.0));
    TRY(scenario_read_num(c, o, path, "direction_deg", 0, &dir));
    w->direction_rad = dir * SIM_DEG;
    TRY(scenario_read_nonneg(c, o, path, "gust_amp_mps", 0, &w->gust_amp_mps, 100.0));
    TRY(scenario_read_pos(c, o, path, "gust_period_s", 0, &w->gust_period_s, 3600.0));
    TRY(scenario_read_pos(c, o, path, "air_density", 0, &w->air_density, 10.0));
    TRY(scenario_read_nonneg(c, o, path, "turbulence_sigma_mps", 0, &w->turb_sigma_mps, 30.0));
    TRY(scenario_read_pos(c, o, path, "turbulence_length_m", 0, &w->turb_length_m, 10000.0));
    double seed = 0;
    TRY(scenario_read_range(c, o, path, "turbulence_seed", 0, &seed, 0.0, 0, 4294967295.0));
    w->turb_seed = (uint32_t)seed;
    TRY(scenario_read_nonneg(c, o, path, "gust_start_s", 0, &w->gust_start_s, 1e7));
    TRY(scenario_read_nonneg(c, o, path, "gust_rise_s", 0, &w->gust_rise_s, 3600.0));
    TRY(scenario_read_range(c, o, path, "gust_peak_mps", 0, &w->gust_peak_mps, -100.0, 0, 100.0));
    TRY(scenario_read_nonneg(c, o, path, "gust_duration_s", 0, &w->gust_duration_s, 3600.0));
    return 0;
}

static int load_profile(ld_ctx *c, const cJSON *o, const char *path, const scenario *s,
                        profile_def *pr)
{
    char p[PATH_LEN];
    TRY(scenario_read_object(c, o, path, KEYS_PROFILE));
    pr->enabled = 1;
    TRY(scenario_read_crane_ref(c, o, path, "crane", s, &pr->crane));
    const crane_def *cd = &s->cranes[pr->crane];
    TRY(scenario_read_axis_ref(c, o, path, "axis", cd, &pr->axis));
    const axis_def *ax = &cd->axes[pr->axis];
    double u = scenario_crane_axis_unit(ax->kind);
    TRY(scenario_read_num(c, o, path, "v_end", 1, &pr->v_end));
    scenario_read_path_key(p, path, "v_end");
    pr->v_end *= u;
    if (fabs(pr->v_end) > ax->v_max * (1 + 1e-12))
        return scenario_read_fail(c, SIM_ESCHEMA, p, "%g exceeds the axis's v_max %g",
                                  pr->v_end / u, ax->v_max / u);
    TRY(scenario_read_num(c, o, path, "t_mid", 1, &pr->t_mid));
    TRY(scenario_read_pos(c, o, path, "tau", 1, &pr->tau, 1e6));
    pr->gain = 100.0 * M_PI; /* seed 002 eq. 3.1.15 */
    TRY(scenario_read_pos(c, o, path, "gain", 0, &pr->gain, 1e6));
    return 0;
}

/* Name, description and /physics, with their defaults. */
static int load_header(ld_ctx *c, const cJSON *root, scenario *s)
{
    const cJSON *sub;
    char sp[PATH_LEN];
    TRY(scenario_read_object(c, root, "", KEYS_ROOT));
    TRY(scenario_read_str(c, root, "", "name", 1, s->name, sizeof s->name));
    TRY(scenario_read_str(c, root, "", "description", 0, s->description, sizeof s->description));

    s->dt = 1.0 / 120.0;
    s->gravity = 9.80665;
    s->sway_damping_ratio = 0.002; /* seed 000 eq. 20: 0.2 % Caughey damping */
    s->prestretch = 1;
    TRY(scenario_read_sub(c, root, "", "physics", KEYS_PHYSICS, &sub, sp));
    if (sub) {
        TRY(scenario_read_range(c, sub, sp, "dt", 0, &s->dt, 0.0, 1, 0.1));
        TRY(scenario_read_range(c, sub, sp, "gravity", 0, &s->gravity, 0.0, 1, 100.0));
        TRY(scenario_read_range(c, sub, sp, "sway_damping_ratio", 0, &s->sway_damping_ratio, 0.0, 0,
                                1.0));
        TRY(scenario_read_bool(c, sub, sp, "prestretch", &s->prestretch));
    }
    return 0;
}

/* /wind and /heave_compensation: the environment the world starts in. */
static int load_environment(ld_ctx *c, const cJSON *root, scenario *s)
{
    const cJSON *sub;
    char sp[PATH_LEN];
    s->wind.air_density = 1.225;
    s->wind.gust_period_s = 10.0;
    s->wind.turb_length_m = WIND_TURB_L_DEFAULT;
    TRY(scenario_read_sub(c, root, "", "wind", KEYS_WIND, &sub, sp));
    if (sub)
        TRY(load_wind(c, sub, sp, &s->wind));
    TRY(scenario_read_sub(c, root, "", "heave_compensation", KEYS_HEAVE, &sub, sp));
    if (sub) {
        int mode = 0;
        TRY(scenario_read_enum(c, sub, sp, "mode", 0, &mode, HEAVE_NAMES));
        s->heave_comp = (heave_comp_mode)mode;
        TRY(scenario_read_nonneg(c, sub, sp, "lag_s", 0, &s->winch_comp_lag_s, 10.0));
    }
    return 0;
}

/* /profiles: prescribed axis velocities, at most one per axis. */
static int load_profiles(ld_ctx *c, const cJSON *root, scenario *s)
{
    const cJSON *arr;
    char p[PATH_LEN];
    int n;
    TRY(scenario_read_array(c, root, "", "profiles", 0, SIM_MAX_AXES, &arr, &n));
    for (int i = 0; i < n; i++) {
        scenario_read_path_idx(p, "/profiles", i);
        TRY(load_profile(c, cJSON_GetArrayItem(arr, i), p, s, &s->profiles[i]));
        for (int j = 0; j < i; j++)
            if (s->profiles[j].crane == s->profiles[i].crane &&
                s->profiles[j].axis == s->profiles[i].axis) {
                scenario_read_path_key(p, p, "axis");
                return scenario_read_fail(c, SIM_ESCHEMA, p,
                                          "the axis already has a profile (/profiles/%d)", j);
            }
        s->n_profiles = i + 1;
    }
    return 0;
}

/* /task: the lift to perform. It lives in the resolved JSON for clients; here it is checked
 * against the loads and targets, and its description kept for the task briefing. */
static int load_task(ld_ctx *c, const cJSON *root, scenario *s)
{
    const cJSON *sub;
    char p[PATH_LEN], sp[PATH_LEN];
    TRY(scenario_read_sub(c, root, "", "task", KEYS_TASK, &sub, sp));
    if (sub) {
        char desc[512];
        int load = -1;
        desc[0] = '\0';
        TRY(scenario_read_str(c, sub, sp, "description", 0, desc, sizeof desc));
        sim_strlcpy(s->task, desc, sizeof s->task); /* a longer text is cut, not refused */
        if (scenario_read_field(sub, "load"))
            TRY(scenario_read_load_ref(c, sub, sp, "load", s, &load));
        if (scenario_read_field(sub, "target")) {
            char id[SIM_ID_LEN] = "";
            int t = -1;
            TRY(scenario_read_str(c, sub, sp, "target", 1, id, sizeof id));
            scenario_read_path_key(p, sp, "target");
            for (int i = 0; i < s->n_targets; i++)
                if (strcmp(s->targets[i].id, id) == 0)
                    t = i;
            if (t < 0)
                return scenario_read_fail(c, SIM_ESCHEMA, p, "no target '%s'", id);
            if (load >= 0 && s->targets[t].load != load)
                return scenario_read_fail(c, SIM_ESCHEMA, p,
                                          "target '%s' is for load '%s', not '%s'", id,
                                          s->bodies[s->targets[t].load].id, s->bodies[load].id);
        }
    }
    return 0;
}

/* /conditions: an array of script lines ("30 gust 8 1.5 6"), parsed as a script against
 * this scenario so that a misspelt crane or a bad number is refused with its index. Only
 * the lines of the conditions of the day may appear: the crew's levers and signals, pause
 * and reset belong to the people. */
static int load_conditions(ld_ctx *c, const cJSON *root, scenario *s)
{
    const cJSON *a = cJSON_GetObjectItemCaseSensitive(root, "conditions");
    if (!a)
        return 0;
    if (!cJSON_IsArray(a))
        return scenario_read_fail(c, SIM_ESCHEMA, "/conditions", "expected an array of script lines");
    size_t used = 0;
    int i = 0;
    const cJSON *e;
    cJSON_ArrayForEach(e, a)
    {
        char p[PATH_LEN];
        snprintf(p, sizeof p, "/conditions/%d", i);
        if (!cJSON_IsString(e) || strchr(e->valuestring, '\n'))
            return scenario_read_fail(c, SIM_ESCHEMA, p, "expected one script line (a string)");
        size_t n = strlen(e->valuestring);
        if (used + n + 2 > sizeof s->conditions)
            return scenario_read_fail(c, SIM_ESCHEMA, p, "the conditions exceed %d bytes",
                                      SIM_CONDITIONS_MAX - 1);
        memcpy(s->conditions + used, e->valuestring, n);
        used += n;
        s->conditions[used++] = '\n';
        s->conditions[used] = '\0';
        i++;
    }
    script sc;
    char err[256];
    if (script_parse(&sc, s->conditions, used, "conditions", s, err, sizeof err) != 0) {
        /* "conditions:LINE: what": line L is /conditions/L-1. */
        int line = 0;
        const char *what = err;
        if (sscanf(err, "conditions:%d:", &line) == 1 && (what = strchr(err + 11, ':')))
            what += 2;
        char p[PATH_LEN];
        snprintf(p, sizeof p, "/conditions/%d", line > 0 ? line - 1 : 0);
        return scenario_read_fail(c, SIM_ESCHEMA, p, "%s", what ? what : err);
    }
    for (int k = 0; k < sc.n; k++) {
        script_cmd_kind kd = sc.cmd[k].kind;
        if (kd != SCMD_WIND && kd != SCMD_TURBULENCE && kd != SCMD_GUST && kd != SCMD_FAULT) {
            char p[PATH_LEN];
            snprintf(p, sizeof p, "/conditions/%d", sc.cmd[k].line - 1);
            script_free(&sc);
            return scenario_read_fail(c, SIM_ESCHEMA, p,
                                      "a condition is a wind, turbulence, gust or fault line");
        }
    }
    script_free(&sc);
    return 0;
}

/* The whole document, section by section: each section may refer only to what the ones
 * before it defined (a hook names its crane, a rope its bodies, a target its load), and
 * the checks across sections come last. */
static int load_root(ld_ctx *c, const cJSON *root, char deffile[][PATH_LEN], scenario *s)
{
    crane_extra ex[SIM_MAX_CRANES];
    rope_extra rx[SIM_MAX_ROPES];
    memset(ex, 0, sizeof ex);
    memset(rx, 0, sizeof rx);
    TRY(load_header(c, root, s));
    TRY(scenario_site_read_ground(c, root, s));
    TRY(scenario_crane_read_all(c, root, deffile, s, ex));
    TRY(scenario_site_read_deck(c, root, s));
    TRY(scenario_site_read_bodies(c, root, s));
    TRY(scenario_site_read_ropes(c, root, s, rx));
    TRY(scenario_site_read_obstacles(c, root, s));
    TRY(scenario_site_read_targets(c, root, s));
    TRY(scenario_site_read_vantages(c, root, s));
    TRY(load_environment(c, root, s));
    TRY(load_profiles(c, root, s));
    TRY(load_task(c, root, s));
    TRY(scenario_site_check_ids(c, s));
    TRY(scenario_site_resolve_ropes(c, s, ex, rx));
    TRY(load_conditions(c, root, s));
    return scenario_check_physics(c, s);
}

/* ------------------------------------------------------------------------------------------
 * Text, files and definitions.
 */

/* Open arrays and objects before byte off of a JSON text, brackets in strings not counted. */
static int nesting_at(const char *text, size_t off)
{
    int depth = 0, in_str = 0;
    for (size_t i = 0; i < off; i++) {
        char ch = text[i];
        if (in_str) {
            if (ch == '\\')
                i++;
            else if (ch == '"')
                in_str = 0;
        } else if (ch == '"') {
            in_str = 1;
        } else if (ch == '[' || ch == '{') {
            depth++;
        } else if (ch == ']' || ch == '}') {
            depth--;
        }
    }
    return depth;
}

/* Parses a whole text; on failure reports FILE:LINE:COL from cJSON's error position. */
static cJSON *parse_text(ld_ctx *c, const char *text, size_t len)
{
    const char *end = NULL;
    cJSON *doc;
    if (memchr(text, '\0', len)) {
        const char *z = memchr(text, '\0', len);
        scenario_read_fail(c, SIM_EPARSE, "", "NUL byte at byte offset %zu", (size_t)(z - text));
        return NULL;
    }
    doc = cJSON_ParseWithOpts(text, &end, 1);
    if (!doc && c->rc == 0) {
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
        /* cJSON stops at the bracket that would open level CJSON_NESTING_LIMIT + 1: that
         * text is not malformed, it is deeper than the parser goes. */
        int deep = off < len && (text[off] == '[' || text[off] == '{') &&
                   nesting_at(text, off) >= CJSON_NESTING_LIMIT;
        c->rc = deep ? SIM_ELIMIT : SIM_EPARSE;
        if (c->err && c->errlen && deep)
            snprintf(c->err, c->errlen,
                     "%s:%zu:%zu: JSON nested deeper than %d levels (byte offset %zu)", c->file,
                     line, col, CJSON_NESTING_LIMIT, off);
        else if (c->err && c->errlen)
            snprintf(c->err, c->errlen, "%s:%zu:%zu: malformed JSON (byte offset %zu%s)", c->file,
                     line, col, off, off >= len ? ", at the end of the text" : "");
    }
    return doc;
}

/* sim_read_file() with the loader's messages. */
static char *read_file(ld_ctx *c, const char *path, const char *jpath, size_t *len)
{
    char *buf = sim_read_file(path, SIM_FILE_MAX, len);
    if (buf)
        return buf;
    if (errno == EFBIG)
        scenario_read_fail(c, SIM_ELIMIT, jpath, "'%s' is larger than %u bytes", path,
                           SIM_FILE_MAX);
    else if (errno == ENOMEM)
        scenario_read_fail(c, SIM_ENOMEM, jpath, "out of memory reading '%s'", path);
    else
        scenario_read_fail(c, SIM_EIO, jpath, "cannot open '%s': %s", path, strerror(errno));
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
        return scenario_read_fail(c, SIM_ELIMIT, "/cranes", "%d entries, at most %d are supported",
                                  cJSON_GetArraySize(cranes), SIM_MAX_CRANES);
    for (cJSON *cr = cranes->child; cr; cr = cr->next, i++) {
        cJSON *def = cJSON_GetObjectItemCaseSensitive(cr, "definition");
        char jp[PATH_LEN], file[PATH_LEN];
        size_t len = 0;
        if (!cJSON_IsString(def))
            continue;
        snprintf(jp, sizeof jp, "/cranes/%d/definition", i);
        if (!def->valuestring[0])
            return scenario_read_fail(c, SIM_ESCHEMA, jp, "empty path");
        if (def->valuestring[0] == '/' || !base_dir || !base_dir[0])
            snprintf(file, sizeof file, "%s", def->valuestring);
        else
            snprintf(file, sizeof file, "%s/%s", base_dir, def->valuestring);
        if (strlen(base_dir ? base_dir : "") + strlen(def->valuestring) + 2 > sizeof file)
            return scenario_read_fail(c, SIM_ELIMIT, jp, "path too long");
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
            return scenario_read_fail(c, SIM_ENOMEM, jp, "out of memory");
        }
        sim_strlcpy(deffile[i], file, PATH_LEN);
    }
    return 0;
}

/* An override that replaces /cranes, /cranes/N or /cranes/N/definition puts a definition
 * there that did not come from the file read for it, so errors inside it must no longer
 * name that file (a path string put there is read by the next resolve_definitions(), which
 * names its file again). ov is an override already applied: "/json/pointer=VALUE". Keys
 * "cranes" and "definition" hold no character RFC 6901 escapes, so tokens compare raw. */
static void override_forget_files(const char *ov, char deffile[][PATH_LEN])
{
    char path[PATH_LEN];
    char *tok[4] = {NULL, NULL, NULL, NULL};
    int n = 0;
    snprintf(path, sizeof path, "%.*s", (int)strcspn(ov, "="), ov);
    for (char *p = path; *p == '/' && n < 4; n++) {
        *p++ = '\0';
        tok[n] = p;
        p += strcspn(p, "/");
    }
    if (n == 0 || n > 3 || strcmp(tok[0], "cranes") != 0)
        return;
    if (n == 3 && strcmp(tok[2], "definition") != 0)
        return;
    for (int i = 0; i < SIM_MAX_CRANES; i++) {
        char idx[16];
        snprintf(idx, sizeof idx, "%d", i);
        if (n == 1 || strcmp(tok[1], idx) == 0)
            deffile[i][0] = '\0';
    }
}

/* Applies one "JSONPATH=VALUE" override to the resolved document. */
static int apply_override(ld_ctx *c, cJSON *root, const char *ov)
{
    const char *eq = strchr(ov, '=');
    char ptr[PATH_LEN], at[PATH_LEN] = "";
    cJSON *node = root, *val;
    size_t plen;
    if (!eq || ov[0] != '/')
        return scenario_read_fail(c, SIM_EINVAL, "", "override '%s': expected /json/path=VALUE",
                                  ov);
    plen = (size_t)(eq - ov);
    if (plen >= sizeof ptr)
        return scenario_read_fail(c, SIM_EINVAL, "", "override '%s': path too long", ov);
    memcpy(ptr, ov, plen);
    ptr[plen] = '\0';

    /* VALUE is JSON; a bare word that is not JSON is a string (a chart id, a mode). */
    val = cJSON_ParseWithOpts(eq + 1, NULL, 1);
    if (!val)
        val = cJSON_CreateString(eq + 1);
    if (!val)
        return scenario_read_fail(c, SIM_ENOMEM, "", "out of memory");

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
        scenario_read_path_key(here, at, key);

        if (cJSON_IsArray(node)) {
            char *e = NULL;
            long idx = strtol(key, &e, 10);
            int n = cJSON_GetArraySize(node);
            if (!key[0] || *e || idx < 0 || idx >= n || (key[0] == '0' && key[1])) {
                cJSON_Delete(val);
                return scenario_read_fail(c, SIM_ESCHEMA, here,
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
            if (!child && !scenario_read_key_known(key)) {
                cJSON_Delete(val);
                return scenario_read_fail(c, SIM_ESCHEMA, here, "override '%s': unknown key '%s'",
                                          ov, key);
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
                    return scenario_read_fail(c, SIM_ENOMEM, here, "out of memory");
                }
            }
            node = child;
        } else {
            cJSON_Delete(val);
            return scenario_read_fail(c, SIM_ESCHEMA, at[0] ? at : "/",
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
        return scenario_read_fail(c, SIM_EINVAL, "", "invalid argument");
    memset(deffile, 0, sizeof deffile);

    /* cJSON wants a terminated text; the caller's may not be. */
    buf = malloc(len + 1);
    s = calloc(1, sizeof *s);
    if (!buf || !s) {
        free(buf);
        free(s);
        return scenario_read_fail(c, SIM_ENOMEM, "", "out of memory");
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
            scenario_read_fail(c, SIM_EINVAL, "", "override %d is NULL", i);
            goto done;
        }
        if (apply_override(c, root, overrides[i]) != 0)
            goto done;
        override_forget_files(overrides[i], deffile);
    }
    /* An override may have swapped a definition for another file. */
    if (resolve_definitions(c, root, base_dir, deffile) != 0)
        goto done;
    if (load_root(c, root, deffile, s) != 0)
        goto done;
    if (resolved_json) {
        *resolved_json = cJSON_PrintUnformatted(root);
        if (!*resolved_json) {
            scenario_read_fail(c, SIM_ENOMEM, "", "out of memory printing the resolved scenario");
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
        return scenario_read_fail(&ctx, SIM_EINVAL, "", "invalid argument");
    if (strlen(path) >= sizeof dir)
        return scenario_read_fail(&ctx, SIM_ELIMIT, "", "path longer than %d characters",
                                  PATH_LEN - 1);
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
