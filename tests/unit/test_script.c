/*
 * test_script.c: the input-script parser and player (common/script.c).
 *
 * Parsing: good scripts resolve to the right commands; every kind of error is refused
 * with "name:LINE: ...". Playback: levers, ramps (values computed here, independently),
 * switches, signals, end, environment commands reaching a world, and that the levers are a
 * pure function of the script and t. The scenario is a small inline JSON text.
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

#include "sim.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* The slew, trolley and hoist axes, the trolley tip and the radius axis both cranes have. */
#define TOWER_AXES_AND_TIP                                                                         \
    "     {\"id\": \"slew\", \"kind\": \"revolute\","                                              \
    "      \"dh\": {\"a\": 0, \"alpha_deg\": 0, \"d\": 0, \"theta_deg\": 0},"                      \
    "      \"min\": -360, \"max\": 360, \"v_max\": 4, \"a_max\": 1, \"initial\": 0,"               \
    "      \"moment_sign\": 0},"                                                                   \
    "     {\"id\": \"trolley\", \"kind\": \"prismatic\","                                          \
    "      \"dh\": {\"a\": 0, \"alpha_deg\": -90, \"d\": 0, \"theta_deg\": 0},"                    \
    "      \"min\": 3, \"max\": 40, \"v_max\": 1, \"a_max\": 0.5, \"initial\": 15,"                \
    "      \"moment_sign\": 1},"                                                                   \
    "     {\"id\": \"hoist\", \"kind\": \"hoist\", \"min\": 1, \"max\": 40, \"v_max\": 1,"         \
    "      \"a_max\": 0.5, \"moment_sign\": -1}],"                                                 \
    "    \"tips\": [{\"id\": \"trolley\", \"frame\": \"trolley\", \"offset\": [0, 1, 0]}],"        \
    "    \"radius_axis\": \"slew\","

/* Two cranes so that ids really are resolved to indices: tc2 is crane 1 and its climbing
 * axis comes first, so its trolley and hoist have other indices than tc1's. Two load charts
 * on tc1 for the chart command. */
static const char scenario_json[] =
    "{\"name\": \"script test site\","
    " \"physics\": {\"dt\": 0.004166666666666667},"
    " \"cranes\": ["
    "  {\"id\": \"tc1\", \"position\": [0, 0, 0], \"chart\": \"main\", \"definition\": {"
    "    \"model\": \"test tower\", \"family\": \"tower\", \"base_offset\": [0, 0, 30],"
    "    \"axes\": [" TOWER_AXES_AND_TIP
    "    \"charts\": [{\"id\": \"main\", \"rows\": [[20, 5000], [40, 2500]]},"
    "                {\"id\": \"reduced\", \"rows\": [[20, 3000], [40, 1500]]}]}},"
    "  {\"id\": \"tc2\", \"position\": [60, 0, 0], \"chart\": \"main\", \"definition\": {"
    "    \"model\": \"test climbing tower\", \"family\": \"tower\", \"base_offset\": [0, 0, 30],"
    "    \"axes\": ["
    "     {\"id\": \"climb\", \"kind\": \"prismatic\","
    "      \"dh\": {\"a\": 0, \"alpha_deg\": 0, \"d\": 0, \"theta_deg\": 0},"
    "      \"min\": 0, \"max\": 10, \"v_max\": 0.01, \"a_max\": 0.01, \"initial\": 0,"
    "      \"moment_sign\": 0}," TOWER_AXES_AND_TIP
    "    \"charts\": [{\"id\": \"main\", \"rows\": [[20, 5000], [40, 2500]]}]}}],"
    " \"hooks\": ["
    "  {\"id\": \"hook1\", \"crane\": \"tc1\", \"mass_kg\": 200, \"radius_m\": 0.3,"
    "   \"position\": [0, 15, 20]},"
    "  {\"id\": \"hook2\", \"crane\": \"tc2\", \"mass_kg\": 200, \"radius_m\": 0.3,"
    "   \"position\": [60, 15, 20]}],"
    " \"ropes\": ["
    "  {\"id\": \"hoist1\", \"kind\": \"hoist\", \"top\": {\"crane\": \"tc1\", \"tip\": "
    "\"trolley\"},"
    "   \"bottom\": {\"body\": \"hook1\"}, \"hoist\": \"hoist\", \"falls\": 2,"
    "   \"ea_n\": 1.0e7},"
    "  {\"id\": \"hoist2\", \"kind\": \"hoist\", \"top\": {\"crane\": \"tc2\", \"tip\": "
    "\"trolley\"},"
    "   \"bottom\": {\"body\": \"hook2\"}, \"hoist\": \"hoist\", \"falls\": 2,"
    "   \"ea_n\": 1.0e7}],"
    " \"wind\": {\"speed_mps\": 3, \"direction_deg\": 0, \"air_density\": 1.2},"
    " \"heave_compensation\": {\"mode\": \"off\", \"lag_s\": 0.4}"
    "}";

typedef struct {
    scenario s;
    script sc;
    char err[512];
} fixture;

static int setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    assert_non_null(f);
    char err[512];
    int rc = scenario_load_string(&f->s, scenario_json, strlen(scenario_json), "inline.json", NULL,
                                  NULL, 0, NULL, err, sizeof err);
    if (rc) {
        print_error("scenario did not load: %s\n", err);
        free(f);
        return -1;
    }
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    fixture *f = *state;
    script_free(&f->sc);
    free(f);
    return 0;
}

/* Parses text; returns the code and leaves the message in f->err. */
static int parse(fixture *f, const char *text)
{
    script_free(&f->sc);
    f->err[0] = '\0';
    return script_parse(&f->sc, text, strlen(text), "t.script", &f->s, f->err, sizeof f->err);
}

static void assert_parse_fails(fixture *f, const char *text, const char *expected_start)
{
    int rc = parse(f, text);
    if (rc != SIM_ESCRIPT || strncmp(f->err, expected_start, strlen(expected_start)) != 0)
        print_error("script:\n%s\nrc %d, message '%s', expected it to start with '%s'\n", text, rc,
                    f->err, expected_start);
    assert_int_equal(rc, SIM_ESCRIPT);
    assert_prefix(f->err, expected_start);
}

static double lever(fixture *f, double t, int crane, int axis)
{
    world_inputs in;
    memset(&in, 0xff, sizeof in); /* every lever must be written, whatever was there */
    script_play(&f->sc, t, &in, NULL, NULL, 0);
    return in.crane[crane].lever[axis];
}

static int crane_index(fixture *f, const char *id)
{
    int c = scenario_find_crane(&f->s, id);
    assert_int_ge(c, 0);
    return c;
}

static int axis_index(fixture *f, const char *crane, const char *axis)
{
    int a = scenario_find_axis(&f->s.cranes[crane_index(f, crane)], axis);
    assert_int_ge(a, 0);
    return a;
}

/* ------------------------------------------------------------------------------------------
 * Parsing
 */

static void test_a_script_with_every_command_parses_into_resolved_commands(void **state)
{
    fixture *f = *state;
    const char *text = "0 lever tc1 slew 0.5\n"
                       "1 ramp tc2 hoist -1 2.5\n"
                       "2 switch tc1 halt on\n"
                       "3 wind 7.5 90\n"
                       "3 wind 7.5 180 2 8\n"
                       "4 heave_comp winch 0.25\n"
                       "5 chart tc1 reduced\n"
                       "6 signal HOIST MOVE_SLOWLY\n"
                       "7 end\n";
    assert_int_equal(parse(f, text), 0);
    assert_int_equal(f->sc.n, 9);
    const script_cmd *c = f->sc.cmd;

    assert_int_equal(c[0].kind, SCMD_LEVER);
    assert_int_equal(c[0].crane, crane_index(f, "tc1"));
    assert_int_equal(c[0].axis, axis_index(f, "tc1", "slew"));
    assert_dbl_eq(c[0].value, 0.5);
    assert_int_equal(c[0].line, 1);

    assert_int_equal(c[1].kind, SCMD_RAMP);
    assert_int_equal(c[1].crane, crane_index(f, "tc2"));
    assert_int_equal(c[1].axis, axis_index(f, "tc2", "hoist"));
    assert_dbl_eq(c[1].value, -1.0);
    assert_dbl_eq(c[1].duration, 2.5);
    assert_dbl_eq(c[1].t, 1.0);

    assert_int_equal(c[2].kind, SCMD_SWITCH);
    assert_string_equal(c[2].word, "halt");
    assert_int_equal(c[2].on, 1);

    assert_int_equal(c[3].kind, SCMD_WIND);
    assert_dbl_eq(c[3].wind[0], 7.5);
    assert_near_lt(c[3].wind[1], M_PI / 2, 1e-15);
    assert_dbl_eq(c[3].wind[2], 0);
    assert_dbl_eq(c[3].wind[3], 0);
    assert_near_lt(c[4].wind[1], M_PI, 1e-15);
    assert_dbl_eq(c[4].wind[2], 2);
    assert_dbl_eq(c[4].wind[3], 8);

    assert_int_equal(c[5].kind, SCMD_HEAVE_COMP);
    assert_int_equal(c[5].on, HEAVE_COMP_WINCH);
    assert_dbl_eq(c[5].value, 0.25);

    assert_int_equal(c[6].kind, SCMD_CHART);
    assert_int_equal(c[6].axis, 1); /* the second chart of tc1 */
    assert_string_equal(c[6].word, "reduced");

    assert_int_equal(c[7].kind, SCMD_SIGNAL);
    assert_string_equal(c[7].word, "HOIST");
    assert_int_equal(c[7].axis, SIG_HOIST);
    assert_int_equal(c[7].on, 1);

    assert_int_equal(c[8].kind, SCMD_END);
    assert_int_equal(c[8].line, 9);
}

static void test_comments_blank_lines_and_crlf_line_ends_are_ignored(void **state)
{
    fixture *f = *state;
    const char *text = "# a lift plan\r\n"
                       "\r\n"
                       "   \t \n"
                       "0.5\tlever tc1 trolley -0.25 # trolley in\r\n"
                       "1 signal STOP#no space before the comment\n"
                       "2 end"; /* no newline at the end of the file */
    assert_int_equal(parse(f, text), 0);
    assert_int_equal(f->sc.n, 3);
    assert_int_equal(f->sc.cmd[0].line, 4);
    assert_dbl_eq(f->sc.cmd[0].t, 0.5);
    assert_dbl_eq(f->sc.cmd[0].value, -0.25);
    assert_string_equal(f->sc.cmd[1].word, "STOP");
    assert_int_equal(f->sc.cmd[2].kind, SCMD_END);
    assert_int_equal(f->sc.cmd[2].line, 6);
}

static void test_an_empty_script_is_valid_and_leaves_every_lever_at_zero(void **state)
{
    fixture *f = *state;
    assert_int_equal(parse(f, ""), 0);
    assert_int_equal(f->sc.n, 0);
    assert_dbl_eq(lever(f, 10, 0, 0), 0.0);
    assert_int_equal(parse(f, "# nothing but a comment\n\n"), 0);
    assert_int_equal(f->sc.n, 0);
}

static void test_heave_compensation_without_a_lag_takes_the_scenarios_lag(void **state)
{
    fixture *f = *state;
    assert_int_equal(parse(f, "0 heave_comp crane\n1 heave_comp off\n"), 0);
    assert_int_equal(f->sc.cmd[0].on, HEAVE_COMP_CRANE);
    assert_dbl_eq(f->sc.cmd[0].value, f->s.winch_comp_lag_s);
    assert_int_equal(f->sc.cmd[1].on, HEAVE_COMP_OFF);
}

static void test_an_unknown_axis_is_refused_with_its_line_and_crane(void **state)
{
    fixture *f = *state;
    assert_parse_fails(f, "0 lever tc1 slew 0\n\n1 lever tc1 trolly 0.5\n",
                       "t.script:3: unknown axis 'trolly' on crane 'tc1'");
    /* and the message lists the axes that exist */
    assert_contains(f->err, "trolley");
}

static void test_an_unknown_crane_is_refused_with_its_line(void **state)
{
    fixture *f = *state;
    assert_parse_fails(f, "0 lever tc9 slew 0\n", "t.script:1: unknown crane 'tc9'");
    assert_parse_fails(f, "0 switch crane halt on\n", "t.script:1: unknown crane 'crane'");
    assert_parse_fails(f, "0 chart tc3 main\n", "t.script:1: unknown crane 'tc3'");
}

static void test_an_unknown_command_switch_mode_or_chart_is_refused(void **state)
{
    fixture *f = *state;
    assert_parse_fails(f, "0 levr tc1 slew 0\n", "t.script:1: unknown command 'levr'");
    assert_int_equal(parse(f, "0 end\n"), 0);
    assert_parse_fails(f, "0 switch tc1 brake on\n", "t.script:1: unknown switch 'brake'");
    assert_parse_fails(f, "0 switch tc1 halt yes\n", "t.script:1: expected 'on' or 'off'");
    assert_parse_fails(f, "0 heave_comp deck\n", "t.script:1: unknown heave compensation mode");
    assert_parse_fails(f, "0 chart tc1 superlift\n",
                       "t.script:1: unknown chart 'superlift' on crane 'tc1'");
    assert_parse_fails(f, "0 chart tc2 reduced\n",
                       "t.script:1: unknown chart 'reduced' on crane 'tc2'");
}

static void test_lever_values_outside_minus_one_to_one_are_refused(void **state)
{
    fixture *f = *state;
    assert_parse_fails(f, "0 lever tc1 slew 1.0001\n", "t.script:1: lever value 1.0001 is outside");
    assert_parse_fails(f, "0 lever tc1 slew -2\n", "t.script:1: lever value -2 is outside");
    assert_parse_fails(f, "0 ramp tc1 slew 5 1\n", "t.script:1: lever value 5 is outside");
    assert_int_equal(parse(f, "0 lever tc1 slew -1\n0 lever tc1 slew 1\n"), 0);
}

static void test_nan_infinity_and_non_numbers_are_refused(void **state)
{
    fixture *f = *state;
    assert_parse_fails(f, "nan lever tc1 slew 0\n", "t.script:1: time 'nan' is not a finite");
    assert_parse_fails(f, "0 lever tc1 slew NaN\n",
                       "t.script:1: lever value 'NaN' is not a finite");
    assert_parse_fails(f, "0 ramp tc1 slew 0 inf\n",
                       "t.script:1: ramp duration 'inf' is not a finite");
    assert_parse_fails(f, "0 wind -Infinity 0\n",
                       "t.script:1: wind speed '-Infinity' is not a finite");
    assert_parse_fails(f, "1e999 end\n", "t.script:1: time '1e999' is out of range");
    assert_parse_fails(f, "0x10 end\n", "t.script:1: time '0x10' is not a number");
    assert_parse_fails(f, "0 lever tc1 slew 0,5\n",
                       "t.script:1: lever value '0,5' is not a number");
    assert_parse_fails(f, "0 lever tc1 slew .\n", "t.script:1: lever value '.' is not a number");
    assert_parse_fails(f, "1e end\n", "t.script:1: time '1e' is not a number");
}

static void test_times_must_ascend_but_may_repeat(void **state)
{
    fixture *f = *state;
    assert_int_equal(parse(f, "0 lever tc1 slew 0\n1 lever tc1 slew 1\n1 lever tc1 slew 0\n"), 0);
    assert_parse_fails(f,
                       "0 lever tc1 slew 0\n"
                       "5 lever tc1 slew 1\n"
                       "# the operator was early\n"
                       "4.5 lever tc1 slew 0\n",
                       "t.script:4: time 4.5 is earlier than 5 on line 2");
    assert_parse_fails(f, "-1 end\n", "t.script:1: time -1 is negative");
}

static void test_wrong_argument_counts_are_refused(void **state)
{
    fixture *f = *state;
    assert_parse_fails(f, "0 lever tc1 slew\n", "t.script:1: 'lever' takes <crane> <axis> <value>");
    assert_parse_fails(f, "0 lever tc1 slew 0 1\n", "t.script:1: 'lever' takes");
    assert_parse_fails(f, "0 ramp tc1 slew 0\n", "t.script:1: 'ramp' takes");
    assert_parse_fails(f, "0 wind\n", "t.script:1: 'wind' takes");
    assert_parse_fails(f, "0 wind 5 0 1\n", "t.script:1: a wind gust needs both");
    assert_parse_fails(f, "0 end now\n", "t.script:1: 'end' takes no arguments");
    assert_parse_fails(f, "0\n", "t.script:1: expected '<time> <command>");
    assert_parse_fails(f, "0 lever tc1 slew 0 1 2 3 4 5 6\n", "t.script:1: too many words");
}

static void test_out_of_range_physical_values_are_refused(void **state)
{
    fixture *f = *state;
    assert_parse_fails(f, "0 ramp tc1 slew 0 -1\n", "t.script:1: ramp duration -1 is negative");
    assert_parse_fails(f, "0 wind -3 0\n", "t.script:1: wind speed -3 m/s is outside");
    assert_parse_fails(f, "0 wind 300 0\n", "t.script:1: wind speed 300 m/s is outside");
    assert_parse_fails(f, "0 wind 5 0 1 0\n", "t.script:1: gust period 0 s must be positive");
    assert_parse_fails(f, "0 heave_comp winch -0.1\n", "t.script:1: heave compensation lag -0.1");
}

static void test_hand_signals_must_be_standard_names(void **state)
{
    fixture *f = *state;
    assert_parse_fails(f, "0 signal HOIST_UP\n", "t.script:1: unknown hand signal 'HOIST_UP'");
    assert_parse_fails(f, "0 signal hoist\n", "t.script:1: unknown hand signal 'hoist'");
    assert_parse_fails(f, "0 signal MOVE_SLOWLY\n", "t.script:1: MOVE_SLOWLY modifies a motion");
    assert_parse_fails(f, "0 signal STOP MOVE_SLOWLY\n",
                       "t.script:1: MOVE_SLOWLY cannot modify STOP");
    assert_parse_fails(f, "0 signal HOIST QUICKLY\n",
                       "t.script:1: expected MOVE_SLOWLY after HOIST");
    assert_int_equal(parse(f, "0 signal LOWER_BOOM_RAISE_LOAD MOVE_SLOWLY\n"), 0);
    assert_string_equal(f->sc.cmd[0].word, "LOWER_BOOM_RAISE_LOAD");
    assert_int_equal(f->sc.cmd[0].crane, -1);
}

/* A lift director signals one crane with "to <crane>" last; without it a signal is to
 * every crane (crane -1). */
static void test_a_signal_may_name_the_crane_it_is_to(void **state)
{
    fixture *f = *state;
    assert_int_equal(parse(f, "0 signal HOIST MOVE_SLOWLY to tc1\n1 signal STOP to tc1\n"
                              "2 signal LOWER\n"),
                     0);
    assert_int_equal(f->sc.n, 3);
    assert_int_equal(f->sc.cmd[0].axis, SIG_HOIST);
    assert_int_equal(f->sc.cmd[0].on, 1);
    assert_int_equal(f->sc.cmd[0].crane, crane_index(f, "tc1"));
    assert_int_equal(f->sc.cmd[1].axis, SIG_STOP);
    assert_int_equal(f->sc.cmd[1].on, 0);
    assert_int_equal(f->sc.cmd[1].crane, crane_index(f, "tc1"));
    assert_int_equal(f->sc.cmd[2].crane, -1);
    assert_parse_fails(f, "0 signal HOIST to tc9\n", "t.script:1: unknown crane 'tc9'");
    assert_parse_fails(f, "0 signal HOIST MOVE_SLOWLY tc1\n",
                       "t.script:1: expected 'to <crane>' at the end of the signal");
    assert_parse_fails(f, "0 signal HOIST to\n", "t.script:1: expected MOVE_SLOWLY after HOIST");
    assert_parse_fails(f, "0 signal STOP MOVE_SLOWLY to tc1\n",
                       "t.script:1: MOVE_SLOWLY cannot modify STOP");
}

static void test_nothing_may_follow_end(void **state)
{
    fixture *f = *state;
    assert_parse_fails(f, "0 lever tc1 slew 0\n10 end\n# fine\n\n11 lever tc1 slew 0\n",
                       "t.script:5: command after 'end' (line 2)");
}

static void test_a_binary_file_is_refused_with_its_line(void **state)
{
    fixture *f = *state;
    static const char bin[] = "0 end\0garbage";
    script_free(&f->sc);
    int rc = script_parse(&f->sc, bin, sizeof bin - 1, "t.script", &f->s, f->err, sizeof f->err);
    assert_int_equal(rc, SIM_ESCRIPT);
    assert_string_equal(f->err, "t.script:1: NUL byte in the line (is this a text file?)");

    char *longline = malloc(3000);
    assert_non_null(longline);
    memset(longline, 'x', 2999);
    memcpy(longline, "0 end\n", 6);
    longline[2999] = '\0';
    assert_parse_fails(f, longline, "t.script:2: line is longer than 1024 characters");
    free(longline);
}

static void test_a_failed_parse_leaves_the_script_empty(void **state)
{
    fixture *f = *state;
    script sc;
    memset(&sc, 0, sizeof sc);
    char text[4096] = "";
    /* More commands than the first allocation holds, then an error. */
    for (int i = 0; i < 100; i++)
        strcat(text, "1 lever tc1 slew 0\n");
    strcat(text, "0 end\n");
    assert_int_equal(
        script_parse(&sc, text, strlen(text), "t.script", &f->s, f->err, sizeof f->err),
        SIM_ESCRIPT);
    assert_int_equal(sc.n, 0);
    assert_null(sc.cmd);
    script_free(&sc);
    script_free(NULL);
}

static void test_signal_names_are_the_osha_set_and_round_trip(void **state)
{
    (void)state;
    static const char *const expected[] = {
        "STOP",
        "EMERGENCY_STOP",
        "HOIST",
        "LOWER",
        "SWING_LEFT",
        "SWING_RIGHT",
        "RAISE_BOOM",
        "LOWER_BOOM",
        "RAISE_BOOM_LOWER_LOAD",
        "LOWER_BOOM_RAISE_LOAD",
        "EXTEND_BOOM",
        "RETRACT_BOOM",
        "TROLLEY_IN",
        "TROLLEY_OUT",
        "TRAVEL",
        "DOG_EVERYTHING",
        "MOVE_SLOWLY",
    };
    for (size_t i = 0; i < sizeof expected / sizeof *expected; i++) {
        assert_string_equal(sim_signal_name((int)i), expected[i]);
        assert_int_equal(sim_signal_find(expected[i]), (int)i);
    }
    for (int i = 0; i < SIG__COUNT; i++)
        assert_int_equal(sim_signal_find(sim_signal_name(i)), i);
    assert_null(sim_signal_name(-1));
    assert_null(sim_signal_name(SIG__COUNT));
    assert_int_equal(sim_signal_find("Hoist"), -1);
    assert_int_equal(sim_signal_find(NULL), -1);
    assert_true(sim_signal_is_motion(SIG_TROLLEY_OUT));
    assert_false(sim_signal_is_motion(SIG_EMERGENCY_STOP));
}

/* ------------------------------------------------------------------------------------------
 * Playback
 */

static void test_a_lever_holds_its_value_until_changed(void **state)
{
    fixture *f = *state;
    assert_int_equal(parse(f, "1 lever tc1 slew 0.5\n3 lever tc1 slew -0.25\n"), 0);
    int c = crane_index(f, "tc1"), a = axis_index(f, "tc1", "slew");
    assert_dbl_eq(lever(f, 0.0, c, a), 0.0);
    assert_dbl_eq(lever(f, 0.999, c, a), 0.0);
    assert_dbl_eq(lever(f, 1.0, c, a), 0.5);
    assert_dbl_eq(lever(f, 2.9, c, a), 0.5);
    assert_dbl_eq(lever(f, 3.0, c, a), -0.25);
    assert_dbl_eq(lever(f, 1000.0, c, a), -0.25);
    /* Other axes and cranes are written too, and stay at zero. */
    assert_dbl_eq(lever(f, 5.0, c, axis_index(f, "tc1", "hoist")), 0.0);
    assert_dbl_eq(lever(f, 5.0, crane_index(f, "tc2"), a), 0.0);
    assert_dbl_eq(lever(f, 5.0, SIM_MAX_CRANES - 1, SIM_MAX_AXES - 1), 0.0);
}

static void test_ramp_interpolates_the_lever_linearly(void **state)
{
    fixture *f = *state;
    /* From 0.2 at t = 2 to -0.6 over 4 s: value(t) = 0.2 + (-0.8) * (t - 2) / 4. */
    assert_int_equal(parse(f, "0 lever tc2 trolley 0.2\n2 ramp tc2 trolley -0.6 4\n"), 0);
    int c = crane_index(f, "tc2"), a = axis_index(f, "tc2", "trolley");
    const double ts[] = {0, 1.5, 2, 2.5, 3, 4, 5.5, 5.999, 6, 7, 60};
    for (size_t i = 0; i < sizeof ts / sizeof *ts; i++) {
        double t = ts[i], expect;
        if (t < 2)
            expect = 0.2;
        else if (t >= 6)
            expect = -0.6;
        else
            expect = 0.2 + (-0.6 - 0.2) * (t - 2) / 4;
        double got = lever(f, t, c, a);
        if (fabs(got - expect) > 1e-12)
            print_error("t %g: lever %.17g, expected %.17g\n", t, got, expect);
        assert_near(got, expect, 1e-12);
    }
}

static void test_a_ramp_started_during_a_ramp_starts_from_the_current_value(void **state)
{
    fixture *f = *state;
    /* 0 -> 1 over 4 s from t = 0; at t = 2 (value 0.5) a new ramp to -1 over 2 s, so
     * value(t) = 0.5 + (-1.5) * (t - 2) / 2 from t = 2 to 4. */
    assert_int_equal(parse(f, "0 ramp tc1 hoist 1 4\n2 ramp tc1 hoist -1 2\n"), 0);
    int c = crane_index(f, "tc1"), a = axis_index(f, "tc1", "hoist");
    assert_near_lt(lever(f, 1.0, c, a), 0.25, 1e-12);
    assert_near_lt(lever(f, 2.0, c, a), 0.5, 1e-12);
    assert_near_lt(lever(f, 3.0, c, a), (0.5 - 1.5 * 0.5), 1e-12);
    assert_dbl_eq(lever(f, 4.0, c, a), -1.0);
    assert_dbl_eq(lever(f, 9.0, c, a), -1.0);
}

static void test_a_ramp_of_zero_duration_is_a_step(void **state)
{
    fixture *f = *state;
    assert_int_equal(parse(f, "1 ramp tc1 slew 0.75 0\n"), 0);
    assert_dbl_eq(lever(f, 0.5, 0, 0), 0.0);
    assert_dbl_eq(lever(f, 1.0, 0, 0), 0.75);
}

static void test_switches_set_and_clear_halt_and_lmi_bypass(void **state)
{
    fixture *f = *state;
    assert_int_equal(parse(f, "1 switch tc1 halt on\n"
                              "2 switch tc2 lmi_bypass on\n"
                              "3 switch tc1 lmi_bypass on\n"
                              "4 switch tc1 halt off\n"),
                     0);
    int c1 = crane_index(f, "tc1"), c2 = crane_index(f, "tc2");
    world_inputs in;
    const struct {
        double t;
        uint32_t sw1, sw2;
    } expect[] = {
        {0.5, 0, 0},
        {1.0, SIM_SW_HALT, 0},
        {2.0, SIM_SW_HALT, SIM_SW_LMI_BYPASS},
        {3.0, SIM_SW_HALT | SIM_SW_LMI_BYPASS, SIM_SW_LMI_BYPASS},
        {4.0, SIM_SW_LMI_BYPASS, SIM_SW_LMI_BYPASS},
    };
    for (size_t i = 0; i < sizeof expect / sizeof *expect; i++) {
        script_play(&f->sc, expect[i].t, &in, NULL, NULL, 0);
        assert_int_equal(in.crane[c1].switches, expect[i].sw1);
        assert_int_equal(in.crane[c2].switches, expect[i].sw2);
    }
}

static void test_signals_are_reported_once_when_reached(void **state)
{
    fixture *f = *state;
    assert_int_equal(parse(f, "1 signal HOIST\n"
                              "1 signal SWING_LEFT MOVE_SLOWLY\n"
                              "2 lever tc1 slew 1\n"
                              "3 signal STOP\n"),
                     0);
    script_cmd sig[4];
    world_inputs in;
    assert_int_equal(script_play(&f->sc, 0.5, &in, NULL, sig, 4), 0);
    assert_int_equal(script_play(&f->sc, 1.0, &in, NULL, sig, 4), 2);
    assert_string_equal(sig[0].word, "HOIST");
    assert_int_equal(sig[0].on, 0);
    assert_string_equal(sig[1].word, "SWING_LEFT");
    assert_int_equal(sig[1].on, 1);
    assert_int_equal(sig[1].line, 2);
    assert_int_equal(script_play(&f->sc, 1.5, &in, NULL, sig, 4), 0);
    assert_int_equal(script_play(&f->sc, 10, &in, NULL, sig, 4), 1);
    assert_int_equal(sig[0].axis, SIG_STOP);
    assert_int_equal(script_play(&f->sc, 11, &in, NULL, sig, 4), 0);
}

static void test_signals_beyond_the_callers_room_are_dropped_not_overrun(void **state)
{
    fixture *f = *state;
    assert_int_equal(parse(f, "1 signal HOIST\n1 signal LOWER\n1 signal STOP\n"), 0);
    script_cmd sig[2];
    memset(sig, 0, sizeof sig);
    assert_int_equal(script_play(&f->sc, 1, NULL, NULL, sig, 1), 1);
    assert_string_equal(sig[0].word, "HOIST");
    assert_string_equal(sig[1].word, ""); /* untouched */
    /* Without a buffer the signals are only counted. */
    assert_int_equal(parse(f, "1 signal HOIST\n1 signal LOWER\n1 signal STOP\n"), 0);
    assert_int_equal(script_play(&f->sc, 1, NULL, NULL, NULL, 0), 3);
}

static void test_end_sets_ended_at_its_time(void **state)
{
    fixture *f = *state;
    assert_int_equal(parse(f, "0 lever tc1 slew 1\n12.5 end\n"), 0);
    world_inputs in;
    script_play(&f->sc, 12.4, &in, NULL, NULL, 0);
    assert_false(f->sc.ended);
    script_play(&f->sc, 12.5, &in, NULL, NULL, 0);
    assert_true(f->sc.ended);
}

/* A script with overlapping ramps, played at two different call rates: the levers at the
 * common times must be bit-identical. */
static void test_playback_does_not_depend_on_how_often_it_is_called(void **state)
{
    fixture *f = *state;
    const char *text = "0 ramp tc1 slew 1 3.3\n"
                       "1.1 ramp tc1 slew -0.7 2.9\n"
                       "1.7 ramp tc2 hoist 0.9 0.37\n"
                       "2.05 lever tc1 trolley 0.4\n"
                       "2.3 ramp tc1 trolley -1 5\n"
                       "4 switch tc2 halt on\n";
    script a, b;
    assert_int_equal(script_parse(&a, text, strlen(text), "a", &f->s, f->err, sizeof f->err), 0);
    assert_int_equal(script_parse(&b, text, strlen(text), "b", &f->s, f->err, sizeof f->err), 0);
    world_inputs ia, ib;
    memset(&ia, 0, sizeof ia); /* padding too, for the byte comparison */
    memset(&ib, 0, sizeof ib);
    for (int k = 0; k <= 240 * 8; k++) {
        double t = k / 240.0;
        script_play(&a, t, &ia, NULL, NULL, 0);
        if (k % 24 == 0) { /* b only every tenth of a second */
            script_play(&b, t, &ib, NULL, NULL, 0);
            assert_memory_equal(&ia, &ib, sizeof ia);
        }
    }
    /* And a third playback that jumps straight to the end agrees too. */
    script c;
    assert_int_equal(script_parse(&c, text, strlen(text), "c", &f->s, f->err, sizeof f->err), 0);
    script_play(&c, 8.0, &ib, NULL, NULL, 0);
    assert_memory_equal(&ia, &ib, sizeof ia);
    script_free(&a);
    script_free(&b);
    script_free(&c);
}

static void test_playing_an_earlier_time_rewinds_the_playback(void **state)
{
    fixture *f = *state;
    assert_int_equal(parse(f, "1 lever tc1 slew 1\n2 switch tc1 halt on\n3 end\n"), 0);
    world_inputs in;
    script_play(&f->sc, 5, &in, NULL, NULL, 0);
    assert_true(f->sc.ended);
    assert_int_equal(in.crane[0].switches, SIM_SW_HALT);
    script_play(&f->sc, 1.5, &in, NULL, NULL, 0);
    assert_false(f->sc.ended);
    assert_int_equal(in.crane[0].switches, 0);
    assert_dbl_eq(in.crane[0].lever[0], 1.0);
    script_play(&f->sc, 0, &in, NULL, NULL, 0);
    assert_dbl_eq(in.crane[0].lever[0], 0.0);
}

static void test_environment_commands_reach_the_world(void **state)
{
    fixture *f = *state;
    world *w = world_create(&f->s);
    assert_non_null(w);
    assert_int_equal(parse(f, "1 wind 12 90 3 6\n2 heave_comp winch\n3 chart tc1 reduced\n"), 0);
    world_inputs in;
    double rho = world_get_state(w)->wind.air_density;

    script_play(&f->sc, 0.5, &in, w, NULL, 0);
    assert_dbl_eq(world_get_state(w)->wind.speed_mps, f->s.wind.speed_mps);

    script_play(&f->sc, 1, &in, w, NULL, 0);
    const wind_def *wd = &world_get_state(w)->wind;
    assert_dbl_eq(wd->speed_mps, 12);
    assert_near_lt(wd->direction_rad, M_PI / 2, 1e-15);
    assert_dbl_eq(wd->gust_amp_mps, 3);
    assert_dbl_eq(wd->gust_period_s, 6);
    assert_dbl_eq(wd->air_density, rho); /* kept */

    script_play(&f->sc, 3, &in, w, NULL, 0);
    assert_int_equal(world_get_state(w)->heave_comp, HEAVE_COMP_WINCH);
    assert_int_equal(world_get_state(w)->crane[crane_index(f, "tc1")].chart, 1);
    world_destroy(w);
}

static void test_instructor_lines_parse_and_reach_the_world_where_they_can(void **state)
{
    fixture *f = *state;
    const char *text = "0 turbulence 1.2 300 7\n"
                       "1 gust 8 1.5 6\n"
                       "2 fault tc1 lmi_drift 15\n"
                       "2 fault all signal_drop announced\n"
                       "3 pause\n3 resume\n3 reset\n"
                       "4 open s0-tower-lift.json\n"
                       "5 end_session\n5 end_session 3\n"
                       "6 fault all clear\n"
                       "7 end\n";
    assert_int_equal(parse(f, text), 0);
    assert_int_equal(f->sc.n, 12);
    assert_int_equal(f->sc.cmd[0].kind, SCMD_TURBULENCE);
    assert_dbl_eq(f->sc.cmd[0].wind[2], 7);
    assert_int_equal(f->sc.cmd[2].kind, SCMD_FAULT);
    assert_int_equal(f->sc.cmd[2].crane, crane_index(f, "tc1"));
    assert_string_equal(f->sc.cmd[2].word, "lmi_drift");
    assert_dbl_eq(f->sc.cmd[2].value, 15);
    assert_int_equal(f->sc.cmd[3].crane, -1);
    /* hidden unless the line says announced */
    assert_int_equal(f->sc.cmd[2].on, 0);
    assert_int_equal(f->sc.cmd[3].on, 1);
    assert_string_equal(f->sc.cmd[3].word, "signal_drop");
    assert_int_equal(f->sc.cmd[4].kind, SCMD_PAUSE);
    assert_int_equal(f->sc.cmd[5].kind, SCMD_RESUME);
    assert_int_equal(f->sc.cmd[6].kind, SCMD_RESET);
    assert_int_equal(f->sc.cmd[7].kind, SCMD_OPEN);
    assert_string_equal(f->sc.cmd[7].word, "s0-tower-lift.json");
    assert_dbl_eq(f->sc.cmd[8].value, 0);
    assert_dbl_eq(f->sc.cmd[9].value, 3);

    world *w = world_create(&f->s);
    assert_non_null(w);
    world_inputs in;
    int c = crane_index(f, "tc1");
    script_play(&f->sc, 1.5, &in, w, NULL, 0);
    const wind_def *wd = &world_get_state(w)->wind;
    assert_dbl_eq(wd->turb_sigma_mps, 1.2);
    assert_dbl_eq(wd->turb_length_m, 300);
    assert_int_equal(wd->turb_seed, 7);
    assert_dbl_eq(wd->gust_peak_mps, 8);
    assert_dbl_eq(wd->gust_start_s, 1); /* the line's time */
    assert_dbl_eq(wd->gust_duration_s, 6);
    script_play(&f->sc, 2, &in, w, NULL, 0);
    assert_dbl_eq(world_get_state(w)->crane[c].lmi_drift_pct, 15);
    script_play(&f->sc, 6, &in, w, NULL, 0);
    assert_dbl_eq(world_get_state(w)->crane[c].lmi_drift_pct, 0);
    world_destroy(w);

    assert_parse_fails(f, "0 fault tc1 lmi_drift\n", "t.script:1: lmi_drift needs");
    assert_parse_fails(f, "0 fault tc1 lmi_drift announced\n", "t.script:1: lmi_drift needs");
    assert_parse_fails(f, "0 fault tc1 clear loudly\n", "t.script:1: only lmi_drift takes");
    assert_parse_fails(f, "0 fault tc1 slew_brake 5\n", "t.script:1: only lmi_drift takes");
    assert_parse_fails(f, "0 fault tc1 brakes\n", "t.script:1: unknown fault 'brakes'");
    assert_parse_fails(f, "0 fault tc9 clear\n", "t.script:1: unknown crane 'tc9'");
    assert_parse_fails(f, "0 gust 8 4 6\n", "t.script:1: gust rise time 4 s is outside");
    assert_parse_fails(f, "0 turbulence 31\n", "t.script:1: turbulence sigma 31 m/s");
    assert_parse_fails(f, "0 turbulence 1 340 1.5\n", "t.script:1: turbulence seed 1.5");
    assert_parse_fails(f, "0 open ../etc.json\n", "t.script:1: '../etc.json' is not a library");
    assert_parse_fails(f, "0 pause now\n", "t.script:1: 'pause' takes no arguments");
}

static void test_errors_name_the_script_even_without_a_name(void **state)
{
    fixture *f = *state;
    script sc;
    const char *text = "0 fly\n";
    assert_int_equal(script_parse(&sc, text, strlen(text), NULL, &f->s, f->err, sizeof f->err),
                     SIM_ESCRIPT);
    assert_prefix(f->err, "script:1: unknown command 'fly'");
    /* A tiny error buffer is still terminated. */
    char tiny[8];
    assert_int_equal(
        script_parse(&sc, text, strlen(text), "long-name.script", &f->s, tiny, sizeof tiny),
        SIM_ESCRIPT);
    assert_int_equal(strlen(tiny), sizeof tiny - 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
#define T(fn) cmocka_unit_test_setup_teardown(fn, setup, teardown)
        T(test_a_script_with_every_command_parses_into_resolved_commands),
        T(test_comments_blank_lines_and_crlf_line_ends_are_ignored),
        T(test_an_empty_script_is_valid_and_leaves_every_lever_at_zero),
        T(test_heave_compensation_without_a_lag_takes_the_scenarios_lag),
        T(test_an_unknown_axis_is_refused_with_its_line_and_crane),
        T(test_an_unknown_crane_is_refused_with_its_line),
        T(test_an_unknown_command_switch_mode_or_chart_is_refused),
        T(test_lever_values_outside_minus_one_to_one_are_refused),
        T(test_nan_infinity_and_non_numbers_are_refused),
        T(test_times_must_ascend_but_may_repeat),
        T(test_wrong_argument_counts_are_refused),
        T(test_out_of_range_physical_values_are_refused),
        T(test_hand_signals_must_be_standard_names),
        T(test_a_signal_may_name_the_crane_it_is_to),
        T(test_nothing_may_follow_end),
        T(test_a_binary_file_is_refused_with_its_line),
        T(test_a_failed_parse_leaves_the_script_empty),
        T(test_signal_names_are_the_osha_set_and_round_trip),
        T(test_a_lever_holds_its_value_until_changed),
        T(test_ramp_interpolates_the_lever_linearly),
        T(test_a_ramp_started_during_a_ramp_starts_from_the_current_value),
        T(test_a_ramp_of_zero_duration_is_a_step),
        T(test_switches_set_and_clear_halt_and_lmi_bypass),
        T(test_signals_are_reported_once_when_reached),
        T(test_signals_beyond_the_callers_room_are_dropped_not_overrun),
        T(test_end_sets_ended_at_its_time),
        T(test_playback_does_not_depend_on_how_often_it_is_called),
        T(test_playing_an_earlier_time_rewinds_the_playback),
        T(test_environment_commands_reach_the_world),
        T(test_errors_name_the_script_even_without_a_name),
        T(test_instructor_lines_parse_and_reach_the_world_where_they_can),
#undef T
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
