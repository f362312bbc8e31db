/*
 * scenario_crane.c: crane definitions and the cranes of a scenario. A definition is the
 * machine (a file in data/cranes/, or inline): its axes in chain order with Denavit-Hartenberg
 * constants, joint limits and rates, the rope tips, the collision boxes, the load charts.
 * An entry of /cranes places a definition on the site and sets its initial axis values
 * and active chart. Errors inside a definition that came from a file name that file and
 * the path inside it; an inline definition's errors carry /cranes/N/definition/...
 */
#include "scenario_local.h"

#include <string.h>

static const char *const FAMILY_NAMES[] = {"tower", "crawler", "gantry", "knuckle", "mobile", NULL};
static const char *const AXIS_NAMES[] = {"revolute", "prismatic", "hoist", "rotator", NULL};
static const char *const PART_NAMES[] = {"structure", "counterweight", "cab", "tracks", NULL};

double scenario_crane_axis_unit(axis_kind k)
{
    return (k == AXIS_REVOLUTE || k == AXIS_ROTATOR) ? SIM_DEG : 1.0;
}

static int get_frame(ld_ctx *c, const cJSON *o, const char *path, const crane_def *cd, int n_dh,
                     int *frame)
{
    char p[PATH_LEN], id[SIM_ID_LEN] = "";
    TRY(scenario_read_str(c, o, path, "frame", 1, id, sizeof id));
    scenario_read_path_key(p, path, "frame");
    if (strcmp(id, "base") == 0) {
        *frame = -1;
        return 0;
    }
    int k = scenario_find_axis(cd, id);
    if (k < 0)
        return scenario_read_fail(c, SIM_ESCHEMA, p,
                                  "no axis '%s' (a frame is 'base' or a revolute or "
                                  "prismatic axis id)",
                                  id);
    if (k >= n_dh)
        return scenario_read_fail(c, SIM_ESCHEMA, p,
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
    TRY(scenario_read_object(c, o, path, KEYS_AXIS));
    TRY(scenario_read_id(c, o, path, "id", 1, ax->id));
    TRY(scenario_read_enum(c, o, path, "kind", 1, &kind, AXIS_NAMES));
    ax->kind = (axis_kind)kind;
    scenario_read_path_key(p, path, "kind");
    /* Frame k is the frame after the k-th axis of the array, so the chain must come first. */
    if (sim_axis_is_dh(ax->kind) && *seen_nondh)
        return scenario_read_fail(c, SIM_ESCHEMA, p,
                                  "a %s axis after a hoist or rotator axis; list the "
                                  "revolute and prismatic axes (the chain) first",
                                  AXIS_NAMES[kind]);
    if (!sim_axis_is_dh(ax->kind))
        *seen_nondh = 1;

    TRY(scenario_read_sub(c, o, path, "dh", KEYS_DH, &dh, dhp));
    if (sim_axis_is_dh(ax->kind)) {
        double alpha = 0, theta = 0;
        if (!dh)
            return scenario_read_missing(c, dhp);
        TRY(scenario_read_num(c, dh, dhp, "a", 0, &ax->a));
        TRY(scenario_read_num(c, dh, dhp, "alpha_deg", 0, &alpha));
        TRY(scenario_read_num(c, dh, dhp, "d", 0, &ax->d));
        TRY(scenario_read_num(c, dh, dhp, "theta_deg", 0, &theta));
        ax->alpha = alpha * SIM_DEG;
        ax->theta = theta * SIM_DEG;
    } else if (dh) {
        return scenario_read_fail(c, SIM_ESCHEMA, dhp,
                                  "dh applies to revolute and prismatic axes only");
    }

    double u = scenario_crane_axis_unit(ax->kind), lo = 0, hi = 0, v = 0, a = 0, q0 = 0;
    TRY(scenario_read_num(c, o, path, "min", 1, &lo));
    TRY(scenario_read_num(c, o, path, "max", 1, &hi));
    scenario_read_path_key(p, path, "max");
    if (!(hi > lo))
        return scenario_read_fail(c, SIM_ESCHEMA, p, "max (%g) must be greater than min (%g)", hi,
                                  lo);
    scenario_read_path_key(p, path, "min");
    if (ax->kind == AXIS_HOIST && !(lo > 0))
        return scenario_read_fail(c, SIM_ESCHEMA, p,
                                  "a hoist's min is a rope length and must be > 0");
    TRY(scenario_read_pos(c, o, path, "v_max", 1, &v, 1e4));
    TRY(scenario_read_pos(c, o, path, "a_max", 1, &a, 1e5));
    /* A hoist's fast gear (light loads): the speed SIM_SW_HOIST_FAST selects. */
    double vf = 0;
    TRY(scenario_read_nonneg(c, o, path, "v_max_fast", 0, &vf, 1e4));
    if (vf > 0 && ax->kind != AXIS_HOIST) {
        scenario_read_path_key(p, path, "v_max_fast");
        return scenario_read_fail(c, SIM_ESCHEMA, p, "only a hoist has a fast gear");
    }
    ax->v_max_fast = vf;
    /* A hoist's initial length comes from the rope it reels (or the scenario); its
     * "initial" in a definition only counts when no rope is reeved on it. */
    *has_initial = scenario_read_field(o, "initial") != NULL && ax->kind != AXIS_HOIST;
    q0 = ax->kind == AXIS_HOIST ? lo : 0.0;
    TRY(scenario_read_num(c, o, path, "initial", 0, &q0));
    scenario_read_path_key(p, path, "initial");
    if (q0 < lo || q0 > hi) {
        if (scenario_read_field(o, "initial"))
            return scenario_read_fail(c, SIM_ESCHEMA, p, "%g is outside the limits [%g, %g]", q0,
                                      lo, hi);
        return scenario_read_fail(c, SIM_ESCHEMA, p,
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
    TRY(scenario_read_int(c, o, path, "moment_sign", 0, &ax->moment_sign, -1, 1));
    return 0;
}

static int load_chart(ld_ctx *c, const cJSON *o, const char *path, chart_def *ch)
{
    const cJSON *rows;
    char rp[PATH_LEN];
    int n;
    TRY(scenario_read_object(c, o, path, KEYS_CHART));
    TRY(scenario_read_id(c, o, path, "id", 1, ch->id));
    TRY(scenario_read_array(c, o, path, "rows", 1, SIM_MAX_CHART_ROWS, &rows, &n));
    scenario_read_path_key(rp, path, "rows");
    if (n == 0)
        return scenario_read_fail(c, SIM_ESCHEMA, rp, "a chart needs at least one row");
    for (int i = 0; i < n; i++) {
        const cJSON *row = cJSON_GetArrayItem(rows, i);
        const cJSON *r, *kg;
        char p[PATH_LEN];
        scenario_read_path_idx(p, rp, i);
        if (!cJSON_IsArray(row) || cJSON_GetArraySize(row) != 2)
            return scenario_read_fail(c, SIM_ESCHEMA, p, "expected [radius_m, capacity_kg]");
        r = cJSON_GetArrayItem(row, 0);
        kg = cJSON_GetArrayItem(row, 1);
        if (!cJSON_IsNumber(r) || !cJSON_IsNumber(kg) || !isfinite(r->valuedouble) ||
            !isfinite(kg->valuedouble))
            return scenario_read_fail(c, SIM_ESCHEMA, p,
                                      "expected two finite numbers [radius_m, "
                                      "capacity_kg]");
        if (!(r->valuedouble > 0) || !(kg->valuedouble > 0) || kg->valuedouble > MASS_MAX)
            return scenario_read_fail(c, SIM_ESCHEMA, p,
                                      "radius and capacity must be > 0 (got [%g, %g])",
                                      r->valuedouble, kg->valuedouble);
        /* The next-longer-radius rule needs a strictly ascending radius column. */
        if (i > 0 && !(r->valuedouble > ch->radius_m[i - 1]))
            return scenario_read_fail(c, SIM_ESCHEMA, p,
                                      "radius %g m is not greater than the row before "
                                      "(%g m); radii must ascend",
                                      r->valuedouble, ch->radius_m[i - 1]);
        ch->radius_m[i] = r->valuedouble;
        ch->capacity_kg[i] = kg->valuedouble;
    }
    ch->rows = n;
    return 0;
}

/* /axes of a definition: the chain (revolute and prismatic) first, then hoists and
 * rotators; ex->n_dh counts the chain. */
static int load_axes(ld_ctx *c, const cJSON *o, const char *path, crane_def *cd, crane_extra *ex)
{
    const cJSON *arr;
    char ap[PATH_LEN], p[PATH_LEN];
    int n, seen_nondh = 0;
    TRY(scenario_read_array(c, o, path, "axes", 1, SIM_MAX_AXES, &arr, &n));
    scenario_read_path_key(ap, path, "axes");
    if (n == 0)
        return scenario_read_fail(c, SIM_ESCHEMA, ap, "a crane needs at least one axis (a hoist)");
    ex->n_dh = 0;
    for (int i = 0; i < n; i++) {
        scenario_read_path_idx(p, ap, i);
        TRY(load_axis(c, cJSON_GetArrayItem(arr, i), p, &cd->axes[i], &seen_nondh,
                      &ex->has_initial[i]));
        for (int j = 0; j < i; j++)
            if (strcmp(cd->axes[j].id, cd->axes[i].id) == 0) {
                scenario_read_path_key(p, p, "id");
                return scenario_read_fail(c, SIM_ESCHEMA, p, "duplicate axis id '%s'",
                                          cd->axes[i].id);
            }
        cd->n_axes = i + 1;
        if (sim_axis_is_dh(cd->axes[i].kind))
            ex->n_dh++;
    }
    return 0;
}

/* /tips: where the ropes hang from, each fixed to a frame of the chain. */
static int load_tips(ld_ctx *c, const cJSON *o, const char *path, crane_def *cd, int n_dh)
{
    const cJSON *arr;
    char ap[PATH_LEN], p[PATH_LEN];
    int n;
    TRY(scenario_read_array(c, o, path, "tips", 1, SIM_MAX_TIPS, &arr, &n));
    scenario_read_path_key(ap, path, "tips");
    if (n == 0)
        return scenario_read_fail(c, SIM_ESCHEMA, ap,
                                  "a crane needs at least one tip for its ropes");
    for (int i = 0; i < n; i++) {
        const cJSON *t = cJSON_GetArrayItem(arr, i);
        tip_def *tp = &cd->tips[i];
        scenario_read_path_idx(p, ap, i);
        TRY(scenario_read_object(c, t, p, KEYS_TIP));
        TRY(scenario_read_id(c, t, p, "id", 1, tp->id));
        TRY(get_frame(c, t, p, cd, n_dh, &tp->frame));
        TRY(scenario_read_vec3(c, t, p, "offset", 0, &tp->offset, 0));
        for (int j = 0; j < i; j++)
            if (strcmp(cd->tips[j].id, tp->id) == 0) {
                scenario_read_path_key(p, p, "id");
                return scenario_read_fail(c, SIM_ESCHEMA, p, "duplicate tip id '%s'", tp->id);
            }
        cd->n_tips = i + 1;
    }
    return 0;
}

/* /parts: the collision and drawing boxes, each fixed to a frame of the chain. */
static int load_parts(ld_ctx *c, const cJSON *o, const char *path, crane_def *cd, int n_dh)
{
    const cJSON *arr;
    char ap[PATH_LEN], p[PATH_LEN];
    int n;
    TRY(scenario_read_array(c, o, path, "parts", 0, SIM_MAX_PARTS, &arr, &n));
    scenario_read_path_key(ap, path, "parts");
    for (int i = 0; i < n; i++) {
        const cJSON *t = cJSON_GetArrayItem(arr, i);
        part_def *pt = &cd->parts[i];
        vec3 size = v3(0, 0, 0);
        int kind = 0;
        scenario_read_path_idx(p, ap, i);
        TRY(scenario_read_object(c, t, p, KEYS_PART));
        TRY(scenario_read_id(c, t, p, "id", 1, pt->id));
        TRY(scenario_read_enum(c, t, p, "kind", 1, &kind, PART_NAMES));
        pt->kind = (part_kind)kind;
        TRY(get_frame(c, t, p, cd, n_dh, &pt->frame));
        TRY(scenario_read_vec3(c, t, p, "center", 1, &pt->center, 0));
        TRY(scenario_read_vec3(c, t, p, "size", 1, &size, 1));
        pt->half = v3scale(size, 0.5);
        for (int j = 0; j < i; j++)
            if (strcmp(cd->parts[j].id, pt->id) == 0) {
                scenario_read_path_key(p, p, "id");
                return scenario_read_fail(c, SIM_ESCHEMA, p, "duplicate part id '%s'", pt->id);
            }
        cd->n_parts = i + 1;
    }
    return 0;
}

/* /radius_axis and /charts: what the load moment limiter needs. */
static int load_capacity(ld_ctx *c, const cJSON *o, const char *path, crane_def *cd)
{
    const cJSON *arr;
    char ap[PATH_LEN], p[PATH_LEN];
    int n;
    cd->radius_axis = -1;
    if (scenario_read_field(o, "radius_axis")) {
        char id[SIM_ID_LEN] = "";
        TRY(scenario_read_str(c, o, path, "radius_axis", 1, id, sizeof id));
        scenario_read_path_key(p, path, "radius_axis");
        int k = scenario_find_axis(cd, id);
        if (k < 0)
            return scenario_read_fail(c, SIM_ESCHEMA, p, "no axis '%s'", id);
        if (cd->axes[k].kind != AXIS_REVOLUTE)
            return scenario_read_fail(c, SIM_ESCHEMA, p, "'%s' is not a revolute (slewing) axis",
                                      id);
        cd->radius_axis = k;
    }

    TRY(scenario_read_array(c, o, path, "charts", 0, SIM_MAX_CHARTS, &arr, &n));
    scenario_read_path_key(ap, path, "charts");
    for (int i = 0; i < n; i++) {
        scenario_read_path_idx(p, ap, i);
        TRY(load_chart(c, cJSON_GetArrayItem(arr, i), p, &cd->charts[i]));
        for (int j = 0; j < i; j++)
            if (strcmp(cd->charts[j].id, cd->charts[i].id) == 0) {
                scenario_read_path_key(p, p, "id");
                return scenario_read_fail(c, SIM_ESCHEMA, p, "duplicate chart id '%s'",
                                          cd->charts[i].id);
            }
        cd->n_charts = i + 1;
    }
    TRY(scenario_read_nonneg(c, o, path, "additional_mass_kg", 0, &cd->additional_mass_kg,
                             MASS_MAX));
    return 0;
}

/* A whole definition, in the order its parts refer to each other: frames are axis ids. */
static int load_definition(ld_ctx *c, const cJSON *o, const char *path, crane_def *cd,
                           crane_extra *ex)
{
    int fam = 0;
    TRY(scenario_read_object(c, o, path, KEYS_DEF));
    TRY(scenario_read_str(c, o, path, "model", 1, cd->model, sizeof cd->model));
    TRY(scenario_read_enum(c, o, path, "family", 1, &fam, FAMILY_NAMES));
    cd->family = (crane_family)fam;
    TRY(scenario_read_vec3(c, o, path, "base_offset", 0, &cd->base_offset, 0));
    TRY(load_axes(c, o, path, cd, ex));
    TRY(load_tips(c, o, path, cd, ex->n_dh));
    TRY(load_parts(c, o, path, cd, ex->n_dh));
    return load_capacity(c, o, path, cd);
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
    TRY(scenario_read_object(c, o, path, KEYS_CRANE));
    TRY(scenario_read_id(c, o, path, "id", 1, cd->id));
    def = scenario_read_field(o, "definition");
    scenario_read_path_key(p, path, "definition");
    if (!def)
        return scenario_read_missing(c, p);
    if (!cJSON_IsObject(def))
        return scenario_read_fail(c, SIM_ESCHEMA, p,
                                  "expected a path to a crane definition or an object");
    if (deffile) {
        const char *saved = c->file;
        c->file = deffile;
        load_definition(c, def, "", cd, ex);
        c->file = saved;
        TRY(c->rc);
    } else {
        TRY(load_definition(c, def, p, cd, ex));
    }
    TRY(scenario_read_vec3(c, o, path, "position", 1, &cd->position, 0));
    TRY(scenario_read_num(c, o, path, "yaw_deg", 0, &yaw));
    cd->yaw = yaw * SIM_DEG;
    TRY(scenario_read_bool(c, o, path, "on_deck", &cd->on_deck));

    /* Initial axis values by axis id, in the axis's unit (degrees or metres). */
    axes = scenario_read_field(o, "axes");
    scenario_read_path_key(p, path, "axes");
    if (axes) {
        if (!cJSON_IsObject(axes))
            return scenario_read_fail(c, SIM_ESCHEMA, p,
                                      "expected an object {axis_id: initial value}");
        for (const cJSON *it = axes->child; it; it = it->next) {
            char ip[PATH_LEN];
            scenario_read_path_key(ip, p, it->string);
            int k = scenario_find_axis(cd, it->string);
            if (k < 0)
                return scenario_read_fail(c, SIM_ESCHEMA, ip, "no axis '%s' on %s", it->string,
                                          cd->model);
            for (const cJSON *jt = axes->child; jt != it; jt = jt->next)
                if (strcmp(jt->string, it->string) == 0)
                    return scenario_read_fail(c, SIM_ESCHEMA, ip, "duplicate key '%s'", it->string);
            if (!cJSON_IsNumber(it))
                return scenario_read_fail(c, SIM_ESCHEMA, ip, "expected a number");
            if (!isfinite(it->valuedouble))
                return scenario_read_fail(c, SIM_ESCHEMA, ip, "not a finite number");
            axis_def *ax = &cd->axes[k];
            double u = scenario_crane_axis_unit(ax->kind), q = it->valuedouble * u;
            if (q < ax->q_min - 1e-12 || q > ax->q_max + 1e-12)
                return scenario_read_fail(c, SIM_ESCHEMA, ip,
                                          "%g is outside the axis limits [%g, %g]", it->valuedouble,
                                          ax->q_min / u, ax->q_max / u);
            ax->q0 = q;
            ex->has_initial[k] = 1;
        }
    }

    cd->chart = 0;
    if (scenario_read_field(o, "chart")) {
        char id[SIM_ID_LEN] = "";
        TRY(scenario_read_str(c, o, path, "chart", 1, id, sizeof id));
        scenario_read_path_key(p, path, "chart");
        cd->chart = -1;
        for (int i = 0; i < cd->n_charts; i++)
            if (strcmp(cd->charts[i].id, id) == 0)
                cd->chart = i;
        if (cd->chart < 0)
            return scenario_read_fail(c, SIM_ESCHEMA, p, "no chart '%s' in %s", id, cd->model);
    }
    return 0;
}

int scenario_crane_read_all(ld_ctx *c, const cJSON *root, char deffile[][PATH_LEN], scenario *s,
                            crane_extra *ex)
{
    const cJSON *arr;
    char p[PATH_LEN];
    int n;
    TRY(scenario_read_array(c, root, "", "cranes", 1, SIM_MAX_CRANES, &arr, &n));
    if (n == 0)
        return scenario_read_fail(c, SIM_ESCHEMA, "/cranes", "a scenario needs at least one crane");
    for (int i = 0; i < n; i++) {
        scenario_read_path_idx(p, "/cranes", i);
        TRY(load_crane(c, cJSON_GetArrayItem(arr, i), p, deffile[i][0] ? deffile[i] : NULL, s, i,
                       &ex[i]));
        TRY(scenario_read_unique_id(c, "/cranes", s->cranes[0].id, sizeof s->cranes[0], i));
        s->n_cranes = i + 1;
    }
    return 0;
}
