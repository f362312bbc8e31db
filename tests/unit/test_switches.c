/*
 * test_switches.c: the operator's live switches (issue 14). The selectors of crane_input
 * (heave compensation, configuration, hoist gear) act on the world as docs/protocol.md 4.4
 * says; scripts set them; the server keeps the selectors when the operator's hands leave
 * the controls and names every change for its `switched` event. The expected values come
 * from the documents (the bit layout, the chart order of the crane definition, the speeds
 * in the definition file), never from running the code under test.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "protocol.h"
#include "server_local.h"
#include "sim.h"

#define S5 CRANE_SOURCE_DIR "/scenarios/s5-knuckle-heave.json"
#define S4 CRANE_SOURCE_DIR "/scenarios/s4-lr1600-capacity.json"
#define S0 CRANE_SOURCE_DIR "/scenarios/s0-tower-lift.json"

static scenario *load(const char *path)
{
    scenario *s = calloc(1, sizeof *s);
    char err[512];
    assert_non_null(s);
    if (scenario_load_file(s, path, NULL, 0, NULL, err, sizeof err) != 0)
        fail_msg("%s", err);
    return s;
}

static void steps(world *w, const world_inputs *in, int n)
{
    for (int i = 0; i < n; i++)
        world_step(w, in, world_scenario(w)->dt);
}

static void the_heave_selector_sets_the_mode_when_it_is_turned(void **state)
{
    (void)state;
    scenario *s = load(S5);
    world *w = world_create(s);
    world_inputs in;
    memset(&in, 0, sizeof in);
    assert_int_equal(world_get_state(w)->heave_comp, HEAVE_COMP_OFF);
    in.crane[0].switches = 1u << 2; /* bits 2-3 = 1: by the crane */
    steps(w, &in, 1);
    assert_int_equal(world_get_state(w)->heave_comp, HEAVE_COMP_CRANE);
    /* A world operation (instructor, script heave_comp line) since stays while the knob
     * stays where it is ... */
    world_set_heave_comp(w, HEAVE_COMP_OFF, 0.1);
    steps(w, &in, 10);
    assert_int_equal(world_get_state(w)->heave_comp, HEAVE_COMP_OFF);
    /* ... and the next turn of the knob wins. */
    in.crane[0].switches = 2u << 2;
    steps(w, &in, 1);
    assert_int_equal(world_get_state(w)->heave_comp, HEAVE_COMP_WINCH);
    /* Mode 3 does not exist: nothing changes. */
    in.crane[0].switches = 3u << 2;
    steps(w, &in, 1);
    assert_int_equal(world_get_state(w)->heave_comp, HEAVE_COMP_WINCH);
    in.crane[0].switches = 0;
    steps(w, &in, 1);
    assert_int_equal(world_get_state(w)->heave_comp, HEAVE_COMP_OFF);
    world_destroy(w);
    free(s);
}

static void the_configuration_switch_selects_the_second_chart(void **state)
{
    (void)state;
    scenario *s = load(S4);
    /* data/cranes/lr1600.json lists "main" (no superlift) first, "superlift" second. */
    assert_string_equal(s->cranes[0].charts[0].id, "main");
    assert_string_equal(s->cranes[0].charts[1].id, "superlift");
    world *w = world_create(s);
    world_inputs in;
    memset(&in, 0, sizeof in);
    assert_int_equal(world_get_state(w)->crane[0].chart, 1); /* the scenario's superlift */
    /* Where a client starts the knob: the alternate configuration, so nothing changes. */
    in.crane[0].switches = script_initial_switches(s, 0);
    assert_int_equal(in.crane[0].switches, 0x10);
    steps(w, &in, 2);
    assert_int_equal(world_get_state(w)->crane[0].chart, 1);
    in.crane[0].switches = 0;
    steps(w, &in, 1);
    assert_int_equal(world_get_state(w)->crane[0].chart, 0);
    in.crane[0].switches = 0x10;
    steps(w, &in, 1);
    assert_int_equal(world_get_state(w)->crane[0].chart, 1);
    world_destroy(w);
    free(s);
}

static void the_fast_gear_doubles_the_tower_cranes_hoist_speed(void **state)
{
    (void)state;
    scenario *s = load(S0);
    int h = scenario_find_axis(&s->cranes[0], "hoist");
    assert_int_not_equal(h, -1);
    /* data/cranes/tower.json: v_max 1.0 m/s, v_max_fast 2.0 m/s, a_max 0.6 m/s^2: full
     * speed after 1.7 s / 3.3 s. Pay out (lever +1) for 5 s from the start. */
    world *w = world_create(s);
    world_inputs in;
    memset(&in, 0, sizeof in);
    in.crane[0].lever[h] = 1.0;
    steps(w, &in, 600);
    assert_near(world_get_state(w)->crane[0].qd[h], 1.0, 1e-9);
    in.crane[0].switches = SIM_SW_HOIST_FAST;
    steps(w, &in, 600);
    assert_near(world_get_state(w)->crane[0].qd[h], 2.0, 1e-9);
    in.crane[0].switches = 0;
    steps(w, &in, 600);
    assert_near(world_get_state(w)->crane[0].qd[h], 1.0, 1e-9);
    world_destroy(w);
    /* A crane without a fast gear ignores the switch: the knuckle boom's winch. */
    scenario *k = load(S5);
    int kh = scenario_find_axis(&k->cranes[0], "winch");
    assert_int_not_equal(kh, -1);
    assert_near(k->cranes[0].axes[kh].v_max_fast, 0.0, 0);
    free(k);
    free(s);
}

static void a_fast_gear_on_an_axis_that_is_not_a_hoist_is_refused(void **state)
{
    (void)state;
    static const char j[] =
        "{\"name\": \"x\", \"cranes\": [{\"id\": \"c\", \"position\": [0, 0, 0], \"definition\": {"
        " \"model\": \"m\", \"family\": \"tower\", \"axes\": ["
        "  {\"id\": \"slew\", \"kind\": \"revolute\", \"dh\": {\"a\": 0, \"alpha_deg\": 0,"
        "   \"d\": 0, \"theta_deg\": 0}, \"min\": -360, \"max\": 360, \"v_max\": 4,"
        "   \"v_max_fast\": 8, \"a_max\": 1, \"initial\": 0}],"
        " \"tips\": [{\"id\": \"t\", \"frame\": \"slew\", \"offset\": [1, 0, 0]}],"
        " \"charts\": [{\"id\": \"main\", \"rows\": [[20, 5000]]}]}}]}";
    scenario *s = calloc(1, sizeof *s);
    char err[512];
    assert_int_equal(scenario_load_string(s, j, sizeof j - 1, "fast.json", NULL, NULL, 0, NULL,
                                          err, sizeof err),
                     SIM_ESCHEMA);
    if (!strstr(err, "/axes/0/v_max_fast: only a hoist has a fast gear"))
        fail_msg("message: %s", err);
    free(s);
}

static void scripts_turn_every_switch_and_start_where_the_scenario_does(void **state)
{
    (void)state;
    scenario *s = load(S5);
    static const char text[] = "1 switch KB heave winch\n"
                               "2 switch KB config alt\n"
                               "3 switch KB hoist_fast on\n"
                               "4 switch KB lmi_bypass on\n"
                               "5 switch KB heave off\n"
                               "6 switch KB config base\n";
    script sc;
    char err[256];
    assert_int_equal(script_parse(&sc, text, sizeof text - 1, "t.script", s, err, sizeof err), 0);
    world_inputs in;
    /* Bits from docs/protocol.md 4.4: heave 2-3, config 0x10, fast 0x20, bypass 0x2. */
    const uint32_t want[] = {0x0, 0x8, 0x18, 0x38, 0x3a, 0x32, 0x22};
    for (int t = 0; t <= 6; t++) {
        script_play(&sc, t + 0.5, &in, NULL, NULL, 0);
        assert_int_equal(in.crane[0].switches, want[t]);
    }
    script_free(&sc);
    /* A scenario that starts with heave compensation by the winch starts the knob there. */
    s->heave_comp = HEAVE_COMP_WINCH;
    assert_int_equal(script_parse(&sc, "", 0, "e.script", s, err, sizeof err), 0);
    script_play(&sc, 1, &in, NULL, NULL, 0);
    assert_int_equal(in.crane[0].switches, 0x8);
    script_free(&sc);
    static const char *const bad[][2] = {
        {"0 switch KB heave deck\n", "t.script:1: switch heave takes off|crane|winch, got 'deck'"},
        {"0 switch KB config superlift\n", "t.script:1: switch config takes base|alt"},
        {"0 switch KB hoist_fast 1\n", "t.script:1: expected 'on' or 'off'"},
        {"0 switch KB gear fast\n", "t.script:1: unknown switch 'gear'"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        assert_int_equal(
            script_parse(&sc, bad[i][0], strlen(bad[i][0]), "t.script", s, err, sizeof err),
            SIM_ESCRIPT);
        if (!strstr(err, bad[i][1]))
            fail_msg("'%s' gave '%s', expected '%s'", bad[i][0], err, bad[i][1]);
    }
    free(s);
}

static void the_server_keeps_the_selectors_when_the_hands_leave(void **state)
{
    (void)state;
    scenario *s = load(S5);
    sv_crane_ctl c;
    sv_input_init(&c, &s->cranes[0]);
    sv_input_operator_joined(&c, 3, 1000);
    msg_input m = {.n_axes = (uint8_t)s->cranes[0].n_axes, .n_frames = 1};
    m.frames[0].seq = 1;
    m.frames[0].switches = SIM_SW_LMI_BYPASS | (2u << 2) | SIM_SW_HOIST_FAST;
    sv_input_result res;
    assert_int_equal(sv_input_apply(&c, &m, 1000, 0, &res), 0);
    assert_int_equal(res.switches_before, 0);
    crane_input out;
    sv_input_fill(&c, &out);
    assert_int_equal(out.switches, 0x2a);
    /* The deadman: the key-switch goes off with the hands, the knobs stay. */
    assert_int_equal(sv_input_deadman(&c, 1000 + SV_DEADMAN_MS), 1);
    sv_input_fill(&c, &out);
    assert_int_equal(out.switches, 0x28);
    /* The operator leaves: the crane halts (bit 0), the knobs still stay. */
    sv_input_operator_left(&c);
    sv_input_fill(&c, &out);
    assert_int_equal(out.switches, 0x29);
    free(s);
}

static void every_switch_change_has_a_name_and_a_state(void **state)
{
    (void)state;
    char b[32];
    assert_int_equal(sv_input_switch_text(0, SIM_SW_LMI_BYPASS, 0, b, sizeof b), 1);
    assert_string_equal(b, "lmi_bypass=on");
    assert_int_equal(sv_input_switch_text(0, SIM_SW_LMI_BYPASS, 1, b, sizeof b), 0);
    /* Three at once, in the order of their bits. */
    uint32_t before = SIM_SW_HALT | (1u << 2), after = (2u << 2) | 0x10 | 0x20;
    const char *want[] = {"halt=off", "heave=winch", "config=alt", "hoist_fast=on"};
    for (int k = 0; k < 4; k++) {
        assert_int_equal(sv_input_switch_text(before, after, k, b, sizeof b), 1);
        assert_string_equal(b, want[k]);
    }
    assert_int_equal(sv_input_switch_text(before, after, 4, b, sizeof b), 0);
    assert_int_equal(sv_input_switch_text(0x10, 0, 0, b, sizeof b), 1);
    assert_string_equal(b, "config=base");
    assert_int_equal(sv_input_switch_text(1u << 2, 0, 0, b, sizeof b), 1);
    assert_string_equal(b, "heave=off");
    assert_string_equal(proto_event_name(PEV_SWITCHED), "switched");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(the_heave_selector_sets_the_mode_when_it_is_turned),
        cmocka_unit_test(the_configuration_switch_selects_the_second_chart),
        cmocka_unit_test(the_fast_gear_doubles_the_tower_cranes_hoist_speed),
        cmocka_unit_test(a_fast_gear_on_an_axis_that_is_not_a_hoist_is_refused),
        cmocka_unit_test(scripts_turn_every_switch_and_start_where_the_scenario_does),
        cmocka_unit_test(the_server_keeps_the_selectors_when_the_hands_leave),
        cmocka_unit_test(every_switch_change_has_a_name_and_a_state),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
