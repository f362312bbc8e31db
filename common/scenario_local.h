/*
 * scenario_local.h: what the files of the scenario loader share, and the only header that
 * includes cJSON. Only scenario*.c include it; the rest of the project sees the scenario
 * struct of sim.h and nothing of JSON.
 *
 *   scenario.c        the whole document: parsing with positions, crane definition files,
 *                     --set overrides, the order of the sections, the public entry points
 *   scenario_read.c   typed values with their JSON paths and errors, the known keys of
 *                     every object (strict keys, "did you mean"), references by id
 *   scenario_crane.c  crane definitions (axes, tips, parts, charts) and the /cranes entries
 *   scenario_site.c   the site: ground, deck, hooks and loads, ropes, obstacles, targets,
 *                     vantage points; default rope lengths from the initial geometry
 *   scenario_check.c  the loaded scenario against physics: what no real site can be
 *   scenario_find.c   look-ups by id (public, sim.h), the bottom layer
 *
 * Calls run one way: scenario.c -> {crane, site, check, read, sim.c}; check -> {site, read};
 * crane, site -> read; all of them -> find. For geometry scenario_site.c uses
 * kinematics.c and scenario_check.c collision.c. Every reader returns 0 or the error
 * recorded in its ld_ctx: the first error wins (later ones are usually its consequences),
 * and TRY() hands it up at once.
 */
#ifndef CRANE_SCENARIO_LOCAL_H
#define CRANE_SCENARIO_LOCAL_H

#include "sim_local.h"

#include <cjson/cJSON.h>

#define PATH_LEN 256    /* JSON paths and file names in messages */
#define COORD_MAX 1.0e5 /* |coordinate| and sizes (m): a site is not 100 km wide */
#define MASS_MAX 5.0e6  /* kg: the heaviest lifts ever made are under 50,000 t */

/* Where errors go: "FILE: /json/path: what is wrong" into err, the first one only. */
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

/* The kinds of object the format has, each with its list of known keys (scenario_read.c). */
typedef enum {
    KEYS_ROOT,
    KEYS_PHYSICS,
    KEYS_SITE,
    KEYS_CRANE,
    KEYS_DEF,
    KEYS_AXIS,
    KEYS_DH,
    KEYS_TIP,
    KEYS_PART,
    KEYS_CHART,
    KEYS_HOOK,
    KEYS_LOAD,
    KEYS_ROPE,
    KEYS_END,
    KEYS_OBST,
    KEYS_TARGET,
    KEYS_VANTAGE,
    KEYS_DECK,
    KEYS_WIND,
    KEYS_HEAVE,
    KEYS_PROFILE,
    KEYS_TASK,
    KEYS__COUNT
} scenario_keys;

/* Per-crane facts the loader needs beyond crane_def while it works. */
typedef struct {
    int n_dh;
    int has_initial[SIM_MAX_AXES]; /* initial value given by the definition or scenario */
} crane_extra;

/* Rope facts resolved after the geometry is known. */
typedef struct {
    int has_length;
    double k_n_per_m; /* > 0 when the stiffness was given as a spring rate */
} rope_extra;

/* ------------------------------------------------------------------------------------------
 * scenario_read.c
 */

/* Records an error (the first one only) and returns the recorded code. */
int scenario_read_fail(ld_ctx *c, int code, const char *path, const char *fmt, ...) LD_PRINTF(4, 5);
/* "ARR/I/id: duplicate id 'ID' (also ARR/J)". */
int scenario_read_dup_id(ld_ctx *c, const char *arr, int i, int j, const char *id);
/* 0 when entry i of the array at arr has an id no earlier entry has; else the error of
 * scenario_read_dup_id() for the first repeat. id0 is entry 0's id, the entries stride
 * bytes apart (s->targets[0].id, sizeof s->targets[0]). */
int scenario_read_unique_id(ld_ctx *c, const char *arr, const char *id0, size_t stride, int i);
int scenario_read_missing(ld_ctx *c, const char *path);

/* JSON pointers (RFC 6901): base + "/key" with '~' and '/' escaped, base + "/i". out may be
 * base itself; a pointer longer than PATH_LEN is cut, the message stays readable. */
void scenario_read_path_key(char *out, const char *base, const char *key);
void scenario_read_path_idx(char *out, const char *base, int i);

/* 1 when key is a key of some object of the format (what an override may create). */
int scenario_read_key_known(const char *key);

static inline const cJSON *scenario_read_field(const cJSON *o, const char *key)
{
    return cJSON_GetObjectItemCaseSensitive(o, key);
}

/* o must be an object whose keys are all known for its kind, none given twice. */
int scenario_read_object(ld_ctx *c, const cJSON *o, const char *path, scenario_keys kind);
/* Optional sub-object o[key] of its kind: *sub NULL when absent; subpath gets its path. */
int scenario_read_sub(ld_ctx *c, const cJSON *o, const char *path, const char *key,
                      scenario_keys kind, const cJSON **sub, char *subpath);

/* Typed fields o[key] at path/key. req: missing is an error; otherwise a missing field
 * leaves the default in *out. */
int scenario_read_num(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                      double *out);
/* A number within [lo, hi]; lo_open makes the lower bound strict (lengths, masses). */
int scenario_read_range(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                        double *out, double lo, int lo_open, double hi);
int scenario_read_pos(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                      double *out, double hi); /* (0, hi] */
int scenario_read_nonneg(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                         double *out, double hi); /* [0, hi] */
int scenario_read_int(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                      int *out, int lo, int hi);
int scenario_read_bool(ld_ctx *c, const cJSON *o, const char *path, const char *key, int *out);
/* Three finite numbers, |x| <= COORD_MAX; positive makes every component > 0 (sizes). */
int scenario_read_vec3(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                       vec3 *out, int positive);
int scenario_read_str(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                      char *buf, size_t len);
/* An id: 1 to SIM_ID_LEN - 1 characters from letters, digits, '_' and '-'. */
int scenario_read_id(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                     char *buf);
/* A string from names (NULL-terminated); *out its index. */
int scenario_read_enum(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                       int *out, const char *const *names);
/* An array of at most max elements, counted before any element is read (so a limit is
 * reported as such); *arr NULL and *n 0 when absent. */
int scenario_read_array(ld_ctx *c, const cJSON *o, const char *path, const char *key, int req,
                        int max, const cJSON **arr, int *n);
/* Entry i of an array section (its JSON object o at path) into scenario s; extra is what
 * the section's reader passed on (the ropes' rope_extra array). 0 or the recorded error. */
typedef int (*scenario_read_entry_fn)(ld_ctx *c, const cJSON *o, const char *path, scenario *s,
                                      int i, void *extra);
/* Reads every entry of arr (from scenario_read_array(); NULL holds none) in order with
 * read(c, entry, "BASE/i", s, i, extra), adding 1 to *n after each, so *n counts what is
 * read so far when one fails. 0 or the first failing entry's error. */
int scenario_read_entries(ld_ctx *c, const cJSON *arr, const char *base,
                          scenario_read_entry_fn read, scenario *s, void *extra, int *n);
/* A whole array section of the document, root[key] (optional, at most max entries, all
 * counted before any is read): scenario_read_array(), then scenario_read_entries() with the
 * base "/KEY". */
int scenario_read_section(ld_ctx *c, const cJSON *root, const char *key, int max,
                          scenario_read_entry_fn read, scenario *s, void *extra, int *n);

/* References by id to what is already loaded: the index into the scenario's arrays. */
int scenario_read_crane_ref(ld_ctx *c, const cJSON *o, const char *path, const char *key,
                            const scenario *s, int *out);
int scenario_read_body_ref(ld_ctx *c, const cJSON *o, const char *path, const char *key,
                           const scenario *s, int *out);
int scenario_read_load_ref(ld_ctx *c, const cJSON *o, const char *path, const char *key,
                           const scenario *s, int *out); /* a body that is a load */
int scenario_read_axis_ref(ld_ctx *c, const cJSON *o, const char *path, const char *key,
                           const crane_def *cd, int *out);

/* ------------------------------------------------------------------------------------------
 * scenario_crane.c
 */

/* Angles in files are degrees: revolute and rotator axes take min, max, initial, v_max and
 * a_max in degrees; returns the factor to SI for an axis of this kind. */
double scenario_crane_axis_unit(axis_kind k);
/* /cranes: every entry with its definition (inline, or inlined from the file named in
 * deffile[i], whose name errors inside it then carry). */
int scenario_crane_read_all(ld_ctx *c, const cJSON *root, char deffile[][PATH_LEN], scenario *s,
                            crane_extra *ex);

/* ------------------------------------------------------------------------------------------
 * scenario_site.c
 */

/* The path of body b's entry: /hooks/i or /loads/j (hooks come first). */
void scenario_site_body_path(char *out, const scenario *s, int b);
int scenario_site_read_ground(ld_ctx *c, const cJSON *root, scenario *s); /* /site */
int scenario_site_read_deck(ld_ctx *c, const cJSON *root, scenario *s);   /* after cranes */
int scenario_site_read_bodies(ld_ctx *c, const cJSON *root, scenario *s); /* /hooks, /loads */
int scenario_site_read_ropes(ld_ctx *c, const cJSON *root, scenario *s, rope_extra *rx);
int scenario_site_read_obstacles(ld_ctx *c, const cJSON *root, scenario *s);
int scenario_site_read_targets(ld_ctx *c, const cJSON *root, scenario *s);
int scenario_site_read_vantages(ld_ctx *c, const cJSON *root, scenario *s);
/* Bodies and obstacles share one namespace (events name them by bare id). */
int scenario_site_check_ids(ld_ctx *c, const scenario *s);
/* Default rope lengths from the initial geometry, and the hoists' initial values from the
 * ropes they reel; refuses a rope far shorter than the distance between its ends. */
int scenario_site_resolve_ropes(ld_ctx *c, scenario *s, crane_extra *ex, const rope_extra *rx);

/* ------------------------------------------------------------------------------------------
 * scenario_check.c
 */

/* Refuses (SIM_ESCHEMA, with the path) what no real site can be: see the file. */
int scenario_check_physics(ld_ctx *c, const scenario *s);

#endif
