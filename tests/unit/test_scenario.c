/*
 * test_scenario.c: the scenario loader (common/scenario*.c). Every shipped scenario loads
 * with the numbers the seeds call for; every file in tests/data/bad/ is refused with its
 * file name and JSON path; --set overrides, limits and chart look-ups. Runs from the
 * repository root (CTest sets the working directory).
 */
#define _POSIX_C_SOURCE 200809L
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include "sim.h"

#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

static scenario *new_scenario(void)
{
    scenario *s = calloc(1, sizeof *s);
    assert_non_null(s);
    return s;
}

/* Loads a file that must load; prints the loader's message when it does not. */
static scenario *load_ok(const char *path, const char *const *ov, int n_ov)
{
    scenario *s = new_scenario();
    char err[512];
    int rc = scenario_load_file(s, path, ov, n_ov, NULL, err, sizeof err);
    if (rc != 0)
        print_error("%s\n", err);
    assert_int_equal(rc, 0);
    return s;
}

static int ends_with(const char *s, const char *suffix)
{
    size_t a = strlen(s), b = strlen(suffix);
    return a >= b && strcmp(s + a - b, suffix) == 0;
}

static void test_every_shipped_scenario_loads(void **state)
{
    (void)state;
    DIR *d = opendir("scenarios");
    struct dirent *e;
    int n = 0;
    assert_non_null(d);
    while ((e = readdir(d)) != NULL) {
        char path[512], err[512];
        char *json = NULL;
        if (!ends_with(e->d_name, ".json"))
            continue;
        snprintf(path, sizeof path, "scenarios/%s", e->d_name);
        scenario *s = new_scenario();
        int rc = scenario_load_file(s, path, NULL, 0, &json, err, sizeof err);
        if (rc != 0)
            print_error("%s\n", err);
        assert_int_equal(rc, 0);
        assert_non_null(json);
        assert_int_ge(s->n_cranes, 1);
        assert_gt(s->dt, 0);
        free(json);
        free(s);
        n++;
    }
    closedir(d);
    assert_int_ge(n, 6);
}

/* Each bad file, the code it must fail with and the JSON path (or line:column) that the
 * message must name. Every .json in tests/data/bad/ must be listed here. */
static const struct {
    const char *file;
    int code;
    const char *where;
} BAD[] = {
    {"unknown-key.json", SIM_ESCHEMA, ": /ropes/1/lenght_m: unknown key 'lenght_m'"},
    {"wrong-type.json", SIM_ESCHEMA, ": /cranes/0/definition/axes/1/v_max: expected a number"},
    {"negative-mass.json", SIM_ESCHEMA, ": /loads/0/mass_kg: must be > 0"},
    {"huge-number.json", SIM_ESCHEMA, ": /loads/0/mass_kg: not a finite number"},
    {"missing-field.json", SIM_ESCHEMA, ": /loads/0/size: missing required field"},
    {"bad-crane-ref.json", SIM_ESCHEMA, ": /hooks/0/crane: no crane 'C9'"},
    {"duplicate-id.json", SIM_ESCHEMA, ": /loads/1/id: duplicate id 'box'"},
    /* Each kind of reference and of id list (read_ref(), scenario_read_unique_id()). */
    {"bad-body-ref.json", SIM_ESCHEMA, ": /ropes/1/bottom/body: no hook or load 'crate'"},
    {"bad-axis-ref.json", SIM_ESCHEMA, ": /ropes/0/hoist: no axis 'winch' on crane 'C1'"},
    {"duplicate-crane-id.json", SIM_ESCHEMA, ": /cranes/1/id: duplicate id 'C1' (also /cranes/0)"},
    {"duplicate-rope-id.json", SIM_ESCHEMA, ": /ropes/1/id: duplicate id 'hoist' (also /ropes/0)"},
    {"duplicate-target-id.json", SIM_ESCHEMA,
     ": /targets/1/id: duplicate id 'spot' (also /targets/0)"},
    /* The path of a duplicate inside a definition extends the element's own path in place. */
    {"duplicate-tip-id.json", SIM_ESCHEMA,
     ": /cranes/0/definition/tips/1/id: duplicate tip id 't'"},
    {"unsorted-chart.json", SIM_ESCHEMA, ": /cranes/0/definition/charts/0/rows/2: "},
    {"too-many-obstacles.json", SIM_ELIMIT, ": /obstacles: 2049 entries"},
    {"too-many-cranes.json", SIM_ELIMIT, ": /cranes: 5 entries"},
    {"malformed.json", SIM_EPARSE, "malformed.json:126:4: malformed JSON"},
    {"bad-definition-path.json", SIM_EIO, ": /cranes/0/definition: cannot open"},
    {"axis-order.json", SIM_ESCHEMA, ": /cranes/0/definition/axes/2/kind: "},
    {"initial-outside-limits.json", SIM_ESCHEMA, ": /cranes/0/axes/trolley: 25 is outside"},
    {"rope-bottom-on-a-tip.json", SIM_ESCHEMA, ": /ropes/0/bottom: "},
    {"target-on-a-hook.json", SIM_ESCHEMA, ": /targets/0/load: 'hook' is a hook block"},
    {"id-too-long.json", SIM_ELIMIT, ": /loads/0/id: longer than 31 characters"},
    {"part-on-hoist-frame.json", SIM_ESCHEMA, ": /cranes/0/definition/parts/0/frame: "},
    {"on-deck-without-deck.json", SIM_ESCHEMA, ": /cranes/0/on_deck: "},
    {"obstacle-on-deck-without-deck.json", SIM_ESCHEMA, ": /obstacles/0/on_deck: the obstacle is on a deck"},
    {"target-on-deck-without-deck.json", SIM_ESCHEMA, ": /targets/0/on_deck: the target is on a deck"},
    {"two-stiffnesses.json", SIM_ESCHEMA, ": /ropes/1: give exactly one of"},
    {"rope-too-short.json", SIM_ESCHEMA, ": /ropes/1/length_m: the ends are 2.000 m apart"},
    {"unknown-chart.json", SIM_ESCHEMA, ": /cranes/0/chart: no chart 'superlift'"},
    /* Deeper than cJSON's CJSON_NESTING_LIMIT (1000): not malformed, too deep. */
    {"deep-nesting.json", SIM_ELIMIT, "deep-nesting.json:1:1009: JSON nested deeper than 1000"},
    /* What no real site can be (common/scenario_check.c). */
    {"inertia-impossible.json", SIM_ESCHEMA,
     ": /loads/0/inertia_kg_m2/2: Izz = 1000 kg m^2 is more than Ixx + Iyy = 200"},
    {"inertia-beyond-its-box.json", SIM_ESCHEMA,
     ": /loads/0/inertia_kg_m2/0: Ixx = 600 kg m^2, but 1000 kg inside the 1 x 1 x 1 m box"},
    {"load-inside-structure.json", SIM_ESCHEMA,
     ": /loads/0/position: 'box' starts inside structure 'wall' (/obstacles/0)"},
    {"load-in-the-ground.json", SIM_ESCHEMA, ": /loads/0/position: 'box' starts 0.300 m into"},
    {"hook-below-load.json", SIM_ESCHEMA,
     ": /hooks/0/position: hook 'hook' starts 1.500 m below the centre of mass of load 'box'"},
    {"target-below-ground.json", SIM_ESCHEMA, ": /targets/0/position: z = -1 is below the ground"},
    {"target-lower-than-its-load-can-rest.json", SIM_ESCHEMA,
     ": /targets/0/position: z = 0.1 is too low"},
    {"target-out-of-reach.json", SIM_ESCHEMA,
     ": /targets/0/position: out of reach: load 'box' hangs from crane 'C1'"},
};

static void test_each_bad_file_is_refused_with_its_file_and_path(void **state)
{
    (void)state;
    scenario *s = new_scenario();
    for (size_t i = 0; i < sizeof BAD / sizeof BAD[0]; i++) {
        char path[512], err[512];
        char *json = (char *)"untouched";
        snprintf(path, sizeof path, "tests/data/bad/%s", BAD[i].file);
        int rc = scenario_load_file(s, path, NULL, 0, &json, err, sizeof err);
        if (rc != BAD[i].code || !strstr(err, path) || !strstr(err, BAD[i].where))
            print_error("%s: rc %d, message \"%s\", expected \"%s\"\n", path, rc, err,
                        BAD[i].where);
        assert_int_equal(rc, BAD[i].code);
        assert_contains(err, path);
        assert_contains(err, BAD[i].where);
        assert_null(json); /* nothing handed out on failure */
    }
    free(s);
}

static void test_every_bad_file_has_an_entry_in_the_table(void **state)
{
    (void)state;
    DIR *d = opendir("tests/data/bad");
    struct dirent *e;
    int n = 0;
    assert_non_null(d);
    while ((e = readdir(d)) != NULL) {
        int found = 0;
        if (!ends_with(e->d_name, ".json"))
            continue;
        for (size_t i = 0; i < sizeof BAD / sizeof BAD[0]; i++)
            found |= strcmp(BAD[i].file, e->d_name) == 0;
        assert_that(found, "tests/data/bad/%s has no entry in BAD[]", e->d_name);
        n++;
    }
    closedir(d);
    assert_int_equal(n, (int)(sizeof BAD / sizeof BAD[0]));
}

/* A small, complete scenario in memory with an inline crane definition. */
static const char MINI[] =
    "{\"name\": \"mini\",\n"
    " \"cranes\": [{\"id\": \"C\", \"position\": [0, 0, 0], \"definition\": {\n"
    "   \"model\": \"post\", \"family\": \"tower\", \"base_offset\": [0, 0, 10],\n"
    "   \"axes\": [{\"id\": \"slew\", \"kind\": \"revolute\", \"dh\": {}, \"min\": -90,\n"
    "              \"max\": 90, \"v_max\": 6, \"a_max\": 3, \"initial\": 30},\n"
    "            {\"id\": \"hoist\", \"kind\": \"hoist\", \"min\": 1, \"max\": 9,\n"
    "             \"v_max\": 1, \"a_max\": 1}],\n"
    "   \"tips\": [{\"id\": \"t\", \"frame\": \"base\", \"offset\": [0, 0, 0]}],\n"
    "   \"charts\": [{\"id\": \"main\", \"rows\": [[5, 3000], [10, 2000], [15, 1000]]}]}}],\n"
    " \"loads\": [{\"id\": \"L\", \"mass_kg\": 1000, \"size\": [2, 1, 0.5],\n"
    "            \"position\": [0, 0, 6], \"yaw_deg\": 90}],\n"
    " \"ropes\": [{\"id\": \"r\", \"kind\": \"hoist\", \"top\": {\"crane\": \"C\", \"tip\": "
    "\"t\"},\n"
    "            \"bottom\": {\"body\": \"L\"}, \"hoist\": \"hoist\", \"ea_n\": 1e7}]\n"
    "}\n";

static int load_mini(scenario *s, const char *text, const char *const *ov, int n_ov, char *err,
                     size_t errlen)
{
    return scenario_load_string(s, text, strlen(text), "mini.json", NULL, ov, n_ov, NULL, err,
                                errlen);
}

/* Replaces the first occurrence of `from` in MINI by `to`. */
static char *mini_with(const char *from, const char *to)
{
    const char *at = strstr(MINI, from);
    assert_non_null(at);
    size_t n = strlen(MINI) - strlen(from) + strlen(to) + 1;
    char *t = malloc(n);
    assert_non_null(t);
    snprintf(t, n, "%.*s%s%s", (int)(at - MINI), MINI, to, at + strlen(from));
    return t;
}

static void test_a_small_scenario_fills_the_struct_in_si_units(void **state)
{
    (void)state;
    scenario *s = new_scenario();
    char err[256];
    assert_int_equal(load_mini(s, MINI, NULL, 0, err, sizeof err), 0);
    assert_string_equal(s->name, "mini");
    assert_near_lt(s->dt, 1.0 / 120.0, 1e-15);
    assert_near_lt(s->gravity, 9.80665, 1e-15);
    assert_near_lt(s->sway_damping_ratio, 0.002, 1e-15);
    assert_int_equal(s->prestretch, 1);
    const crane_def *c = &s->cranes[0];
    assert_int_equal(c->n_axes, 2);
    assert_near_lt(c->axes[0].q0, 30 * PI / 180, 1e-12); /* degrees in, radians out */
    assert_near_lt(c->axes[0].v_max, 6 * PI / 180, 1e-12);
    assert_near_lt(c->axes[0].q_min, -PI / 2, 1e-12);
    assert_near_lt(c->axes[1].q0, 4.0, 1e-12); /* hoist = rope length 10 - 6 */
    assert_int_equal(c->axes[1].moment_sign, -1);
    assert_int_equal(c->radius_axis, -1);
    assert_near_lt(s->bodies[0].yaw, PI / 2, 1e-12);
    /* Solid box inertia: m/12 (b^2 + c^2). */
    assert_near_lt(s->bodies[0].inertia.x, 1000.0 / 12 * (1 + 0.25), 1e-9);
    assert_near_lt(s->bodies[0].half.x, 1.0, 1e-12);
    assert_near_lt(s->ropes[0].length0, 4.0, 1e-12);
    assert_near_lt(s->ropes[0].damping_ratio, 0.05, 1e-15);
    assert_int_equal(s->ropes[0].falls, 1);
    assert_int_equal(s->ropes[0].crane, 0);
    assert_int_equal(s->ropes[0].hoist_axis, 1);
    assert_near_lt(s->wind.air_density, 1.225, 1e-15);
    free(s);
}

static void test_unknown_key_is_refused_with_its_path(void **state)
{
    (void)state;
    scenario *s = new_scenario();
    char err[256];
    char *t = mini_with("\"ea_n\": 1e7", "\"ea_n\": 1e7, \"lenght\": 3");
    assert_int_equal(load_mini(s, t, NULL, 0, err, sizeof err), SIM_ESCHEMA);
    assert_string_equal(err, "mini.json: /ropes/0/lenght: unknown key 'lenght'");
    free(t);
    t = mini_with("\"ea_n\": 1e7", "\"ea_n\": 1e7, \"lenght_m\": 3");
    assert_int_equal(load_mini(s, t, NULL, 0, err, sizeof err), SIM_ESCHEMA);
    assert_contains(err, "unknown key 'lenght_m' (did you mean 'length_m'?)");
    free(t);
    t = mini_with("\"model\": \"post\"", "\"model\": \"post\", \"modle\": 1");
    assert_int_equal(load_mini(s, t, NULL, 0, err, sizeof err), SIM_ESCHEMA);
    assert_contains(err, "mini.json: /cranes/0/definition/modle: unknown key");
    free(t);
    free(s);
}

static void test_a_duplicated_key_is_refused_not_silently_dropped(void **state)
{
    (void)state;
    scenario *s = new_scenario();
    char err[256];
    char *t = mini_with("\"mass_kg\": 1000", "\"mass_kg\": 1000, \"mass_kg\": 2000");
    assert_int_equal(load_mini(s, t, NULL, 0, err, sizeof err), SIM_ESCHEMA);
    assert_contains(err, "/loads/0/mass_kg: duplicate key");
    free(t);
    free(s);
}

static void test_malformed_json_reports_line_and_column(void **state)
{
    (void)state;
    scenario *s = new_scenario();
    char err[256];
    /* Line 10 of MINI holds the load; drop the comma after its mass. */
    char *t = mini_with("\"mass_kg\": 1000,", "\"mass_kg\": 1000");
    assert_int_equal(load_mini(s, t, NULL, 0, err, sizeof err), SIM_EPARSE);
    assert_contains(err, "mini.json:10:");
    free(t);
    const char *trunc = "{\"name\": \"x\",\n \"cranes\": [";
    assert_int_equal(scenario_load_string(s, trunc, strlen(trunc), "t.json", NULL, NULL, 0, NULL,
                                          err, sizeof err),
                     SIM_EPARSE);
    assert_contains(err, "t.json:2:");
    free(s);
}

static void test_text_is_read_by_length_and_a_nul_byte_is_refused(void **state)
{
    (void)state;
    scenario *s = new_scenario();
    char err[256];
    size_t n = strlen(MINI);
    char *t = malloc(n + 8);
    assert_non_null(t);
    memcpy(t, MINI, n);
    memcpy(t + n, "garbage", 8); /* beyond len: must not be read */
    assert_int_equal(scenario_load_string(s, t, n, "m", NULL, NULL, 0, NULL, err, sizeof err), 0);
    t[20] = '\0';
    assert_int_equal(scenario_load_string(s, t, n, "m", NULL, NULL, 0, NULL, err, sizeof err),
                     SIM_EPARSE);
    assert_contains(err, "NUL byte at byte offset 20");
    free(t);
    free(s);
}

static void test_set_overrides_change_values_before_validation(void **state)
{
    (void)state;
    const char *ov[] = {"/physics/dt=0.002",
                        "/cranes/0/position/0=5.5",
                        "/cranes/0/definition/axes/1/v_max=0.75",
                        "/cranes/0/chart=main",
                        "/wind/speed_mps=12",
                        "/physics/prestretch=false"};
    scenario *s = load_ok("scenarios/s0-tower-lift.json", ov, 6);
    assert_near_lt(s->dt, 0.002, 1e-15);
    assert_near_lt(s->cranes[0].position.x, 5.5, 1e-15);
    assert_near_lt(s->cranes[0].axes[1].v_max, 0.75, 1e-15);
    assert_near_lt(s->wind.speed_mps, 12, 1e-15);
    assert_int_equal(s->prestretch, 0);
    free(s);
}

static void test_set_override_can_create_a_known_missing_key(void **state)
{
    (void)state;
    scenario *s = new_scenario();
    char err[256];
    const char *ov[] = {"/deck/heave_amp_m=0.5", "/cranes/0/on_deck=true"};
    assert_int_equal(load_mini(s, MINI, ov, 2, err, sizeof err), 0);
    assert_int_equal(s->deck.enabled, 1);
    assert_near_lt(s->deck.heave_amp_m, 0.5, 1e-15);
    assert_int_equal(s->cranes[0].on_deck, 1);
    free(s);
}

static void test_bad_set_overrides_are_refused_with_the_override_text(void **state)
{
    (void)state;
    scenario *s = new_scenario();
    char err[256];
    const char *bad_index[] = {"/cranes/3/position/0=1"};
    assert_int_equal(load_mini(s, MINI, bad_index, 1, err, sizeof err), SIM_ESCHEMA);
    assert_contains(err, "/cranes/3");
    assert_contains(err, "override '/cranes/3/position/0=1'");

    const char *unknown[] = {"/physics/dtt=0.01"};
    assert_int_equal(load_mini(s, MINI, unknown, 1, err, sizeof err), SIM_ESCHEMA);
    assert_contains(err, "/physics/dtt");
    assert_contains(err, "unknown key 'dtt'");

    const char *no_eq[] = {"/physics/dt"};
    assert_int_equal(load_mini(s, MINI, no_eq, 1, err, sizeof err), SIM_EINVAL);
    assert_contains(err, "override '/physics/dt'");

    const char *through_number[] = {"/loads/0/mass_kg/x=1"};
    assert_int_equal(load_mini(s, MINI, through_number, 1, err, sizeof err), SIM_ESCHEMA);
    assert_contains(err, "/loads/0/mass_kg");

    /* A known key in the wrong object passes the override and is caught by validation. */
    const char *wrong_place[] = {"/physics/mass_kg=3"};
    assert_int_equal(load_mini(s, MINI, wrong_place, 1, err, sizeof err), SIM_ESCHEMA);
    assert_contains(err, "/physics/mass_kg: unknown key");

    /* A bare word is a string; a string where a number belongs is a type error. */
    const char *word[] = {"/physics/dt=fast"};
    assert_int_equal(load_mini(s, MINI, word, 1, err, sizeof err), SIM_ESCHEMA);
    assert_contains(err, "/physics/dt: expected a number");
    free(s);
}

static void test_conditions_are_script_lines_checked_with_their_index(void **state)
{
    (void)state;
    scenario *s = new_scenario();
    char err[256];
    char crane_fault[128];
    assert_int_equal(load_mini(s, MINI, NULL, 0, err, sizeof err), 0);
    snprintf(crane_fault, sizeof crane_fault, "/conditions=[\"1 gust 8 0.5 2\",\"2 fault %s lmi_drift 20\"]",
             s->cranes[0].id);
    const char *ok[] = {crane_fault};
    assert_int_equal(load_mini(s, MINI, ok, 1, err, sizeof err), 0);
    char want[128];
    snprintf(want, sizeof want, "1 gust 8 0.5 2\n2 fault %s lmi_drift 20\n", s->cranes[0].id);
    assert_string_equal(s->conditions, want);

    const char *bad_crane[] = {"/conditions=[\"1 gust 8 0.5 2\",\"2 fault nosuch clear\"]"};
    assert_int_equal(load_mini(s, MINI, bad_crane, 1, err, sizeof err), SIM_ESCHEMA);
    assert_contains(err, "/conditions/1: unknown crane 'nosuch'");
    const char *lever[] = {"/conditions=[\"0 pause\"]"};
    assert_int_equal(load_mini(s, MINI, lever, 1, err, sizeof err), SIM_ESCHEMA);
    assert_contains(err, "/conditions/0: a condition is a wind, turbulence, gust or fault");
    const char *not_array[] = {"/conditions=\"1 gust 8 0.5 2\""};
    assert_int_equal(load_mini(s, MINI, not_array, 1, err, sizeof err), SIM_ESCHEMA);
    assert_contains(err, "/conditions: expected an array");
    free(s);
}

static void test_override_can_swap_a_definition_for_a_file(void **state)
{
    (void)state;
    const char *ov[] = {"/cranes/0/definition=\"../data/cranes/mobile.json\"",
                        "/cranes/1/definition=\"../data/cranes/mobile.json\""};
    /* s1 already uses mobile.json; re-resolving after the override must still work. */
    scenario *s = load_ok("scenarios/s1-tandem-beam.json", ov, 2);
    assert_int_equal(s->cranes[0].family, CRANE_MOBILE);
    free(s);
}

static void test_errors_inside_a_definition_file_name_that_file(void **state)
{
    (void)state;
    scenario *s = new_scenario();
    char err[512];
    const char *ov[] = {"/cranes/0/definition/axes/1/v_max=-1"};
    assert_int_equal(
        scenario_load_file(s, "scenarios/s0-tower-lift.json", ov, 1, NULL, err, sizeof err),
        SIM_ESCHEMA);
    assert_contains(err, "data/cranes/tower.json: /axes/1/v_max: must be > 0");
    free(s);
}

/* An override that puts an inline definition where a file's was (or a whole crane entry)
 * made errors inside it name the old file with a path inside that file. */
static void test_an_override_that_inlines_a_definition_names_the_scenario(void **state)
{
    (void)state;
    scenario *s = new_scenario();
    char err[512];
    const char *def = "{\"model\": \"post\", \"family\": \"tower\", \"axes\": [{\"id\": \"h\", "
                      "\"kind\": \"hoist\", \"min\": 1, \"max\": 9, \"v_max\": -1, "
                      "\"a_max\": 1}], \"tips\": [{\"id\": \"t\", \"frame\": \"base\"}]}";
    char ov1[512], ov2[600];
    snprintf(ov1, sizeof ov1, "/cranes/0/definition=%s", def);
    snprintf(ov2, sizeof ov2,
             "/cranes/0={\"id\": \"TC1\", \"position\": [0, 0, 0], \"definition\": %s}", def);
    const char *inline_def[] = {ov1}, *whole_crane[] = {ov2};
    assert_int_equal(
        scenario_load_file(s, "scenarios/s0-tower-lift.json", inline_def, 1, NULL, err, sizeof err),
        SIM_ESCHEMA);
    assert_string_equal(err, "scenarios/s0-tower-lift.json: /cranes/0/definition/axes/0/v_max: "
                             "must be > 0 (got -1)");
    assert_int_equal(scenario_load_file(s, "scenarios/s0-tower-lift.json", whole_crane, 1, NULL,
                                        err, sizeof err),
                     SIM_ESCHEMA);
    assert_string_equal(err, "scenarios/s0-tower-lift.json: /cranes/0/definition/axes/0/v_max: "
                             "must be > 0 (got -1)");
    /* Replaced by a path again, the definition's errors name that file (here a scenario
     * file read as a definition). */
    const char *as_file[] = {ov1, "/cranes/0/definition=\"../tests/data/bad/unknown-key.json\""};
    assert_int_equal(
        scenario_load_file(s, "scenarios/s0-tower-lift.json", as_file, 2, NULL, err, sizeof err),
        SIM_ESCHEMA);
    assert_string_equal(err, "scenarios/../tests/data/bad/unknown-key.json: /name: unknown key "
                             "'name'");
    free(s);
}

/* The contact model used to keep the first 32 obstacles near a body and drop the rest
 * silently: a load set on a pad listed after 40 posts around it fell through the pad. */
/* MINI with the load put on the ground at x = 30 and n obstacles of `kind`, 0.4 m cubes on a
 * line `spacing` apart from x = 28, under the load. */
static char *mini_with_cribs(int n, const char *kind, double spacing)
{
    size_t cap = 16384, len = 0;
    char *t = malloc(cap);
    assert_non_null(t);
    const char *head = strstr(MINI, " \"loads\"");
    assert_non_null(head);
    len += (size_t)snprintf(t + len, cap - len, "%.*s", (int)(head - MINI), MINI);
    len +=
        (size_t)snprintf(t + len, cap - len,
                         " \"loads\": [{\"id\": \"beam\", \"mass_kg\": 1000, \"size\": [4, 1, 0.5],"
                         " \"position\": [30, 0, 0.65]}],\n \"obstacles\": [");
    for (int i = 0; i < n; i++)
        len += (size_t)snprintf(t + len, cap - len,
                                "%s{\"id\": \"crib%d\", \"kind\": \"%s\", \"size\": [0.4, 0.4, "
                                "0.4], \"position\": [%g, 0, 0]}",
                                i ? ", " : "", i, kind, 28.0 + spacing * i);
    len += (size_t)snprintf(t + len, cap - len, "]}\n");
    assert_in_range(len, 0, cap - 1);
    return t;
}

static void test_a_load_on_more_supports_than_its_anchors_is_refused_with_its_path(void **state)
{
    (void)state;
    scenario *s = new_scenario();
    char err[512] = "";
    /* Five supports under a 4 m beam: (5 + ground) x 4 points = 24 anchors, the most a body
     * has; six are one support too many. */
    char *t = mini_with_cribs(5, "support", 0.5);
    int rc = load_mini(s, t, NULL, 0, err, sizeof err);
    if (rc != 0)
        print_error("%s\n", err);
    assert_int_equal(rc, 0);
    free(t);
    t = mini_with_cribs(6, "support", 0.5);
    rc = load_mini(s, t, NULL, 0, err, sizeof err);
    print_message("%s\n", err);
    assert_int_equal(rc, SIM_ELIMIT);
    assert_contains(err, "mini.json: /loads/0: 'beam' could rest on 6 supports at once");
    assert_contains(err, "28 contact points, more than the 24 friction anchors");
    free(t);
    free(s);
}

static void test_a_site_with_more_touching_pairs_than_a_world_keeps_is_refused(void **state)
{
    (void)state;
    scenario *s = new_scenario();
    char err[512] = "";
    /* 140 structures within reach of each other around one load: more than 128 pairs. */
    char *t = mini_with_cribs(140, "structure", 0.02);
    int rc = load_mini(s, t, NULL, 0, err, sizeof err);
    print_message("%s\n", err);
    assert_int_equal(rc, SIM_ELIMIT);
    assert_contains(err, "mini.json: /loads/0: up to ");
    assert_contains(err, "collision pairs could touch at once");
    assert_contains(err, "more than the 128 a world keeps");
    free(t);
    free(s);
}

static void test_a_sling_keeps_the_length_it_was_given(void **state)
{
    (void)state;
    scenario *s = new_scenario();
    char err[512] = "";
    /* A second load hung 1.5 m under the first by two slings, one given 1.8 m. */
    char *t1 = mini_with("\"yaw_deg\": 90}]",
                         "\"yaw_deg\": 90}, {\"id\": \"M\", \"mass_kg\": 100, \"size\": "
                         "[0.5, 0.5, 0.5], \"position\": [0, 0, 4]}]");
    const char *from = "\"ea_n\": 1e7}]";
    const char *to = "\"ea_n\": 1e7},\n {\"id\": \"given\", \"kind\": \"sling\", \"top\": "
                     "{\"body\": \"L\", \"point\": [0, 0, -0.25]}, \"bottom\": {\"body\": "
                     "\"M\", \"point\": [0, 0, 0.25]}, \"ea_n\": 1e7, \"length_m\": 1.8},\n "
                     "{\"id\": \"spanned\", \"kind\": \"sling\", \"top\": {\"body\": \"L\", "
                     "\"point\": [0, 0, -0.25]}, \"bottom\": {\"body\": \"M\", \"point\": [0, 0, "
                     "0.25]}, \"ea_n\": 1e7}]";
    const char *at = strstr(t1, from);
    assert_non_null(at);
    size_t n = strlen(t1) - strlen(from) + strlen(to) + 1;
    char *t = malloc(n);
    assert_non_null(t);
    snprintf(t, n, "%.*s%s%s", (int)(at - t1), t1, to, at + strlen(from));
    free(t1);
    int rc = load_mini(s, t, NULL, 0, err, sizeof err);
    if (rc != 0)
        print_error("%s\n", err);
    assert_int_equal(rc, 0);
    int g = scenario_find_rope(s, "given"), sp = scenario_find_rope(s, "spanned");
    assert_int_equal(s->ropes[g].length_given, 1);
    assert_float_equal(s->ropes[g].length0, 1.8, 0);
    assert_int_equal(s->ropes[sp].length_given, 0);
    assert_float_equal(s->ropes[sp].length0, 1.5, 1e-12);
    assert_int_equal(s->ropes[0].length_given, 0); /* a hoist rope's is its drum's */
    free(t);
    free(s);
}

static void test_a_load_among_many_obstacles_rests_on_the_last_one_listed(void **state)
{
    (void)state;
    enum { POSTS = 40 };
    size_t cap = 8192, n = 0;
    char *t = malloc(cap);
    assert_non_null(t);
    const char *head = strstr(MINI, " \"loads\"");
    assert_non_null(head);
    n += (size_t)snprintf(t + n, cap - n, "%.*s", (int)(head - MINI), MINI);
    n += (size_t)snprintf(t + n, cap - n,
                          " \"loads\": [{\"id\": \"L\", \"mass_kg\": 1000, \"size\": [1, 1, 0.5],"
                          " \"position\": [30, 0, 1.25]}],\n \"obstacles\": [");
    for (int i = 0; i < POSTS; i++) /* around the load, 0.3 m from its sides */
        n += (size_t)snprintf(t + n, cap - n,
                              "{\"id\": \"post%d\", \"kind\": \"structure\", \"size\": [0.05, "
                              "0.05, 0.05], \"center\": [%g, %g, 1.25]},",
                              i, 30 + (i % 2 ? 0.85 : -0.85), -0.45 + 0.9 * (i / 2) / (POSTS / 2));
    n += (size_t)snprintf(t + n, cap - n,
                          "{\"id\": \"pad\", \"kind\": \"support\", \"size\": [2, 2, 1], "
                          "\"position\": [30, 0, 0]}]}\n");
    assert_in_range(n, 0, cap - 1);
    scenario *s = new_scenario();
    char err[256] = "";
    int rc = load_mini(s, t, NULL, 0, err, sizeof err);
    if (rc != 0)
        print_error("%s\n", err);
    assert_int_equal(rc, 0);
    assert_int_equal(s->n_obstacles, POSTS + 1);
    world *w = world_create(s);
    assert_non_null(w);
    for (int i = 0; i < 240; i++) /* 2 s */
        world_step(w, NULL, s->dt);
    const world_state *st = world_get_state(w);
    int load = scenario_find_body(s, "L");
    assert_float_equal(st->body[load].x.z, 1.25, 0.01); /* on the pad, not on the ground */
    world_destroy(w);
    free(s);
    free(t);
}

static void test_limits_are_refused_with_elimit_and_the_path(void **state)
{
    (void)state;
    scenario *s = new_scenario();
    char err[256];
    char name[200];
    memset(name, 'x', sizeof name - 1);
    name[sizeof name - 1] = '\0';
    char over[260];
    snprintf(over, sizeof over, "/name=\"%s\"", name);
    const char *ov[] = {over};
    assert_int_equal(load_mini(s, MINI, ov, 1, err, sizeof err), SIM_ELIMIT);
    assert_contains(err, "mini.json: /name: longer than 95 characters");

    char *t = mini_with("[[5, 3000], [10, 2000], [15, 1000]]",
                        "[[1,1],[2,1],[3,1],[4,1],[5,1],[6,1],[7,1],[8,1],[9,1],[10,1],"
                        "[11,1],[12,1],[13,1],[14,1],[15,1],[16,1],[17,1],[18,1],[19,1],[20,1],"
                        "[21,1],[22,1],[23,1],[24,1],[25,1],[26,1],[27,1],[28,1],[29,1],[30,1],"
                        "[31,1],[32,1],[33,1],[34,1],[35,1],[36,1],[37,1],[38,1],[39,1],[40,1],"
                        "[41,1],[42,1],[43,1],[44,1],[45,1],[46,1],[47,1],[48,1],[49,1]]");
    assert_int_equal(load_mini(s, t, NULL, 0, err, sizeof err), SIM_ELIMIT);
    assert_contains(err, "/cranes/0/definition/charts/0/rows: 49 entries");
    free(t);
    free(s);
}

static void test_superlift_chart_gives_58_5_t_at_35_1_m_and_88_4_percent(void **state)
{
    (void)state;
    scenario *s = load_ok("scenarios/s4-lr1600-capacity.json", NULL, 0);
    const crane_def *c = &s->cranes[0];
    assert_string_equal(c->charts[c->chart].id, "superlift");
    assert_near_lt(sim_chart_capacity(c, 35.1), 58500, 1e-9);
    assert_near_lt(sim_chart_capacity(c, 34.0), 65500, 1e-9);
    assert_dbl_eq(sim_chart_capacity(c, 200.0), 0);
    /* Seed 004 eq. 3: module + rigging + block (all on the hoist rope) + additional. */
    double suspended = 0;
    for (int b = 0; b < s->n_bodies; b++)
        suspended += s->bodies[b].mass_kg;
    suspended += c->additional_mass_kg;
    assert_near_lt(suspended, 51717, 1e-9);
    double pct = 100.0 * suspended / sim_chart_capacity(c, 35.1);
    assert_near_lt(pct, 88.4, 0.05);
    /* The boom head is at 35.1 m from the slew axis, the hook hangs straight below it. */
    int hook = scenario_find_body(s, "load_block");
    assert_int_ge(hook, 0);
    assert_near_lt(s->bodies[hook].position.x, 35.1, 1e-9);
    assert_near_lt(s->bodies[hook].mass_kg, 3200, 1e-9);
    assert_near_lt(s->bodies[hook].rigging_mass_kg, 1300, 1e-9);
    assert_int_equal(s->bodies[hook].rotator_axis, scenario_find_axis(c, "rigging"));
    /* The main chart is lower at the same radius. */
    crane_def main = *c;
    main.chart = 0;
    assert_lt(sim_chart_capacity(&main, 35.1), 58500);
    free(s);
}

static void test_gantry_cables_take_ea_from_spring_rate_and_length(void **state)
{
    (void)state;
    scenario *s = load_ok("scenarios/s2-gantry-travel.json", NULL, 0);
    assert_near_lt(s->gravity, 9.81, 1e-15);
    for (int i = 0; i < 2; i++) {
        int r = scenario_find_rope(s, i ? "lift_r" : "lift_l");
        assert_int_ge(r, 0);
        assert_near_lt(s->ropes[r].length0, 2.0, 1e-9);
        assert_near_lt(s->ropes[r].ea_n / s->ropes[r].length0, 3e5, 1e-6);
        assert_near_lt(s->ropes[r].damping_ns_per_m, 4000, 1e-12);
        assert_dbl_eq(s->ropes[r].damping_ratio, 0);
    }
    int h = scenario_find_rope(s, "hanging");
    int load = scenario_find_body(s, "load");
    assert_int_equal(s->ropes[h].bottom.a, load);
    assert_near_lt(s->bodies[load].mass_kg * s->gravity, 98100, 1e-6);
    assert_int_equal(s->n_profiles, 1);
    const profile_def *p = &s->profiles[0];
    assert_int_equal(p->axis, scenario_find_axis(&s->cranes[0], "travel"));
    assert_near_lt(p->v_end, 0.25, 1e-15);
    assert_near_lt(p->t_mid, 3, 1e-15);
    assert_near_lt(p->tau, 1, 1e-15);
    assert_near_lt(p->gain, 100 * PI, 1e-9);
    free(s);
}

static void test_wire_swing_has_a_4_59_m_25_mm_wire_2_m_off_centre(void **state)
{
    (void)state;
    scenario *s = load_ok("scenarios/s3-wire-swing.json", NULL, 0);
    const rope_def *w = &s->ropes[scenario_find_rope(s, "wire")];
    assert_near_lt(w->length0, 4.59, 1e-9);
    assert_near_lt(w->ea_n, 1e11 * 0.58 * PI * 0.025 * 0.025 / 4, 1e-3);
    const body_def *b = &s->bodies[scenario_find_body(s, "load")];
    assert_near_lt(b->mass_kg, 10000, 1e-12);
    assert_near_lt(b->position.x, 2.0, 1e-12);
    assert_int_equal(s->prestretch, 1);
    free(s);
}

static void test_knuckle_crane_stands_on_a_heaving_deck(void **state)
{
    (void)state;
    scenario *s = load_ok("scenarios/s5-knuckle-heave.json", NULL, 0);
    assert_int_equal(s->cranes[0].on_deck, 1);
    assert_int_equal(s->deck.enabled, 1);
    assert_near_lt(s->deck.heave_amp_m, 1.0, 1e-15);
    assert_near_lt(s->deck.heave_period_s, 10.0, 1e-15);
    assert_int_equal(s->heave_comp, HEAVE_COMP_OFF);
    assert_int_equal(s->cranes[0].family, CRANE_KNUCKLE);
    /* The basket lands on a place on the deck, which heaves with it. */
    assert_int_equal(s->n_targets, 1);
    assert_int_equal(s->targets[0].on_deck, 1);
    free(s);
}

static void test_tower_demo_hangs_the_hook_under_the_trolley(void **state)
{
    (void)state;
    scenario *s = load_ok("scenarios/s0-tower-lift.json", NULL, 0);
    const crane_def *c = &s->cranes[0];
    int hoist = scenario_find_rope(s, "hoist");
    /* Trolley at 20 m, 1 m under the 45 m jib; the hook block is at 5.5 m. */
    assert_near_lt(s->ropes[hoist].length0, 38.5, 1e-9);
    assert_near_lt(c->axes[scenario_find_axis(c, "hoist")].q0, 38.5, 1e-9);
    assert_int_equal(s->ropes[hoist].falls, 2);
    assert_int_equal(s->n_vantages, 3);
    assert_int_equal(s->n_targets, 1);
    assert_int_equal(s->targets[0].load, scenario_find_body(s, "bundle"));
    /* position of an obstacle is its footprint: the truck bed box stands on the ground. */
    assert_near_lt(s->obstacles[0].center.z, 0.6, 1e-12);
    assert_near_lt(sim_chart_capacity(c, 21.0), 9100, 1e-9);
    assert_near_lt(sim_chart_capacity(c, 5.0), 10000, 1e-9);
    free(s);
}

static void test_resolved_json_reloads_to_the_same_scenario(void **state)
{
    (void)state;
    const char *files[] = {"scenarios/s0-tower-lift.json", "scenarios/s4-lr1600-capacity.json",
                           "scenarios/s2-gantry-travel.json"};
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
        scenario *a = new_scenario(), *b = new_scenario();
        char err[256], *json = NULL;
        assert_int_equal(scenario_load_file(a, files[i], NULL, 0, &json, err, sizeof err), 0);
        assert_non_null(json);
        assert_not_contains(json, "\"definition\":\""); /* definitions are inlined */
        assert_int_equal(scenario_load_string(b, json, strlen(json), "resolved", NULL, NULL, 0,
                                              NULL, err, sizeof err),
                         0);
        assert_memory_equal(a, b, sizeof *a);
        free(json);
        free(a);
        free(b);
    }
}

static void test_find_functions_return_indices_or_minus_one(void **state)
{
    (void)state;
    scenario *s = load_ok("scenarios/s1-tandem-beam.json", NULL, 0);
    assert_int_equal(scenario_find_crane(s, "B"), 1);
    assert_int_equal(scenario_find_crane(s, "Z"), -1);
    assert_int_equal(scenario_find_body(s, "beam"), 2);
    assert_int_equal(scenario_find_rope(s, "leg_b"), 3);
    assert_int_equal(scenario_find_axis(&s->cranes[0], "telescope"), 2);
    assert_int_equal(scenario_find_axis(&s->cranes[0], "nope"), -1);
    assert_int_equal(scenario_find_crane(NULL, "A"), -1);
    assert_int_equal(scenario_find_axis(NULL, "slew"), -1);
    free(s);
}

static void test_bad_arguments_and_tiny_error_buffers_are_safe(void **state)
{
    (void)state;
    scenario *s = new_scenario();
    char err[16];
    assert_int_equal(scenario_load_file(NULL, "x", NULL, 0, NULL, err, sizeof err), SIM_EINVAL);
    assert_int_equal(scenario_load_file(s, NULL, NULL, 0, NULL, err, sizeof err), SIM_EINVAL);
    assert_int_equal(scenario_load_file(s, "no/such/file.json", NULL, 0, NULL, err, sizeof err),
                     SIM_EIO);
    assert_in_range(strlen(err), 0, sizeof err - 1);
    assert_int_equal(
        scenario_load_file(s, "tests/data/bad/unknown-key.json", NULL, 0, NULL, NULL, 0),
        SIM_ESCHEMA);
    assert_int_equal(load_mini(s, MINI, NULL, 1, err, sizeof err), SIM_EINVAL);
    free(s);
}

/* sim_read_file(): the whole file, NUL-terminated; over the limit EFBIG; missing ENOENT. */
static void test_read_file_reads_it_whole_and_refuses_what_is_too_large(void **state)
{
    (void)state;
    char path[] = "/tmp/test_scenario_read_XXXXXX";
    int fd = mkstemp(path);
    assert_int_ge(fd, 0);
    FILE *f = fdopen(fd, "w");
    assert_non_null(f);
    for (int i = 0; i < 10000; i++) /* past the first 4 KiB buffer */
        fputc('a' + i % 26, f);
    assert_int_equal(fclose(f), 0);
    size_t len = 0;
    char *text = sim_read_file(path, 10000, &len);
    assert_non_null(text);
    assert_int_equal(len, 10000);
    assert_int_equal(text[0], 'a');
    assert_int_equal(text[9999], 'a' + 9999 % 26);
    assert_int_equal(text[10000], '\0');
    free(text);
    errno = 0;
    assert_null(sim_read_file(path, 9999, &len));
    assert_int_equal(errno, EFBIG);
    remove(path);
    errno = 0;
    assert_null(sim_read_file(path, 10000, &len));
    assert_int_equal(errno, ENOENT);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_shipped_scenario_loads),
        cmocka_unit_test(test_read_file_reads_it_whole_and_refuses_what_is_too_large),
        cmocka_unit_test(test_each_bad_file_is_refused_with_its_file_and_path),
        cmocka_unit_test(test_every_bad_file_has_an_entry_in_the_table),
        cmocka_unit_test(test_a_small_scenario_fills_the_struct_in_si_units),
        cmocka_unit_test(test_unknown_key_is_refused_with_its_path),
        cmocka_unit_test(test_a_duplicated_key_is_refused_not_silently_dropped),
        cmocka_unit_test(test_malformed_json_reports_line_and_column),
        cmocka_unit_test(test_text_is_read_by_length_and_a_nul_byte_is_refused),
        cmocka_unit_test(test_set_overrides_change_values_before_validation),
        cmocka_unit_test(test_set_override_can_create_a_known_missing_key),
        cmocka_unit_test(test_bad_set_overrides_are_refused_with_the_override_text),
        cmocka_unit_test(test_override_can_swap_a_definition_for_a_file),
        cmocka_unit_test(test_errors_inside_a_definition_file_name_that_file),
        cmocka_unit_test(test_an_override_that_inlines_a_definition_names_the_scenario),
        cmocka_unit_test(test_a_load_among_many_obstacles_rests_on_the_last_one_listed),
        cmocka_unit_test(test_a_load_on_more_supports_than_its_anchors_is_refused_with_its_path),
        cmocka_unit_test(test_a_site_with_more_touching_pairs_than_a_world_keeps_is_refused),
        cmocka_unit_test(test_a_sling_keeps_the_length_it_was_given),
        cmocka_unit_test(test_limits_are_refused_with_elimit_and_the_path),
        cmocka_unit_test(test_superlift_chart_gives_58_5_t_at_35_1_m_and_88_4_percent),
        cmocka_unit_test(test_gantry_cables_take_ea_from_spring_rate_and_length),
        cmocka_unit_test(test_wire_swing_has_a_4_59_m_25_mm_wire_2_m_off_centre),
        cmocka_unit_test(test_knuckle_crane_stands_on_a_heaving_deck),
        cmocka_unit_test(test_tower_demo_hangs_the_hook_under_the_trolley),
        cmocka_unit_test(test_resolved_json_reloads_to_the_same_scenario),
        cmocka_unit_test(test_find_functions_return_indices_or_minus_one),
        cmocka_unit_test(test_bad_arguments_and_tiny_error_buffers_are_safe),
        cmocka_unit_test(test_conditions_are_script_lines_checked_with_their_index),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
