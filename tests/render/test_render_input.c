/*
 * test_render_input.c: the windowed client's input maps without a window: the key map per
 * crane family follows docs/operating.md (seed 004's crawler map, the tower map), Shift
 * halves a lever, the gamepad's dead-zone and trigger pair work, a gamepad mapping file is
 * read and a broken one is refused with its byte offset, and the signal keys give the
 * OSHA signals, and the F1 help names every key the binding table binds for each role.
 * Also the PNG writer's output reads back byte for byte.
 */
#define _POSIX_C_SOURCE 200809L
#include "client.h"
#include "gfx_local.h"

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

static scenario *load(const char *name)
{
    char path[512], err[512];
    snprintf(path, sizeof path, "%s/scenarios/%s", CRANE_SOURCE_DIR, name);
    scenario *s = calloc(1, sizeof *s);
    assert_non_null(s);
    assert_int_equal(scenario_load_file(s, path, NULL, 0, NULL, err, sizeof err), 0);
    return s;
}

static double lever_for_key(const input_map *m, const scenario *s, int key, const char *axis,
                            int shift)
{
    win_input in;
    memset(&in, 0, sizeof in);
    in.down[key] = 1;
    in.shift = shift;
    crane_input ci;
    memset(&ci, 0, sizeof ci);
    input_map_levers(m, &in, &ci);
    int a = scenario_find_axis(&s->cranes[0], axis);
    assert_int_ge(a, 0);
    return ci.lever[a];
}

static void test_crawler_keys_follow_seed_004(void **state)
{
    (void)state;
    scenario *s = load("s4-lr1600-capacity.json");
    input_map m;
    char err[256];
    input_map_build(&m, s, 0, NULL, err, sizeof err);
    assert_dbl_eq(lever_for_key(&m, s, WK_LETTER('W'), "travel", 0), 1.0);
    assert_dbl_eq(lever_for_key(&m, s, WK_LETTER('S'), "travel", 0), -1.0);
    assert_dbl_eq(lever_for_key(&m, s, WK_LETTER('A'), "slew", 0), 1.0);
    assert_dbl_eq(lever_for_key(&m, s, WK_LETTER('D'), "slew", 0), -1.0);
    assert_dbl_eq(lever_for_key(&m, s, WK_LETTER('I'), "luff", 0), 1.0);
    assert_dbl_eq(lever_for_key(&m, s, WK_LETTER('O'), "luff", 0), -1.0);
    assert_dbl_eq(lever_for_key(&m, s, WK_LETTER('K'), "hoist", 0), -1.0); /* up: rope shorter */
    assert_dbl_eq(lever_for_key(&m, s, WK_LETTER('L'), "hoist", 0), 1.0);
    assert_dbl_eq(lever_for_key(&m, s, WK_LETTER('H'), "rigging", 0), 1.0);
    assert_dbl_eq(lever_for_key(&m, s, WK_LETTER('J'), "rigging", 0), -1.0);
    assert_dbl_eq(lever_for_key(&m, s, WK_LETTER('A'), "slew", 1), 0.5); /* Shift: fine */
    assert_non_null(strstr(m.help, "slew"));
    free(s);
}

static void test_tower_keys_drive_slew_trolley_and_hoist(void **state)
{
    (void)state;
    scenario *s = load("s0-tower-lift.json");
    input_map m;
    char err[256];
    input_map_build(&m, s, 0, NULL, err, sizeof err);
    assert_dbl_eq(lever_for_key(&m, s, WK_LETTER('A'), "slew", 0), 1.0);
    assert_dbl_eq(lever_for_key(&m, s, WK_LETTER('W'), "trolley", 0), 1.0);
    assert_dbl_eq(lever_for_key(&m, s, WK_LETTER('S'), "trolley", 0), -1.0);
    assert_dbl_eq(lever_for_key(&m, s, WK_LETTER('K'), "hoist", 0), -1.0);
    free(s);
}

static void test_gamepad_dead_zone_and_triggers(void **state)
{
    (void)state;
    scenario *s = load("s0-tower-lift.json");
    input_map m;
    char err[256], path[512];
    snprintf(path, sizeof path, "%s/data/input/gamepad.json", CRANE_SOURCE_DIR);
    input_map_build(&m, s, 0, path, err, sizeof err);
    assert_string_equal(err, "");
    win_input in;
    memset(&in, 0, sizeof in);
    in.gamepad = 1;
    in.pad_axes[4] = in.pad_axes[5] = -1; /* triggers released */
    in.pad_axes[0] = 0.1f;                /* inside the dead-zone */
    crane_input ci;
    memset(&ci, 0, sizeof ci);
    input_map_levers(&m, &in, &ci);
    int slew = scenario_find_axis(&s->cranes[0], "slew"),
        hoist = scenario_find_axis(&s->cranes[0], "hoist");
    assert_dbl_eq(ci.lever[slew], 0.0);
    in.pad_axes[0] = 1.0f; /* full right: swing right = negative slew */
    in.pad_axes[5] = 1.0f; /* right trigger: lower */
    input_map_levers(&m, &in, &ci);
    assert_near(ci.lever[slew], -1.0, 1e-6);
    assert_near(ci.lever[hoist], 1.0, 1e-6);
    free(s);
}

static void test_broken_gamepad_file_is_refused_with_its_offset(void **state)
{
    (void)state;
    scenario *s = load("s0-tower-lift.json");
    char path[] = "/tmp/crane-pad-XXXXXX";
    int fd = mkstemp(path);
    assert_int_ge(fd, 0);
    FILE *f = fdopen(fd, "w");
    fputs("{\"deadzone\": 0.2, \"left_x\" \"slew\"}", f);
    fclose(f);
    input_map m;
    char err[256];
    input_map_build(&m, s, 0, path, err, sizeof err);
    remove(path);
    fprintf(stderr, "%s\n", err);
    assert_non_null(strstr(err, "byte 27: expected ':'"));
    assert_int_ge(m.pad_axis_for[0], 0); /* the built-in mapping is used */
    free(s);
}

static void test_signal_keys_give_osha_signals(void **state)
{
    (void)state;
    assert_int_equal(input_signal_for_key(WK_SPACE), SIG_STOP);
    assert_int_equal(input_signal_for_key(WK_BACKSPACE), SIG_EMERGENCY_STOP);
    assert_int_equal(input_signal_for_key(WK_LETTER('H')), SIG_HOIST);
    assert_int_equal(input_signal_for_key(WK_LETTER('A')), SIG_SWING_LEFT);
    assert_int_equal(input_signal_for_key(WK_LETTER('O')), SIG_TROLLEY_OUT);
    assert_int_equal(input_signal_for_key(WK_LETTER('C')), -1); /* camera, not a signal */
    assert_int_equal(input_signal_for_key(WK_LETTER('U')), -1);
}

/* docs/operating.md, "Switches": E cycles heave compensation off / crane / winch, Q the
 * hoist gear, F3 the configuration, F4 the key-switch; the gamepad's X, A, D-pad up and
 * Start the same; a crane without the switch ignores its key. Bits: docs/protocol.md 4.4. */
static void test_switch_keys_and_buttons_follow_the_operating_page(void **state)
{
    (void)state;
    scenario *s = load("s3-offshore-transfer.json"); /* on a deck, two charts, no fast gear */
    input_map m;
    char err[256];
    input_map_build(&m, s, 0, NULL, err, sizeof err);
    uint32_t sw = 0;
    sw = input_map_switch_key(&m, WK_LETTER('E'), sw);
    assert_int_equal(sw, 0x4);
    sw = input_map_switch_key(&m, WK_LETTER('E'), sw);
    assert_int_equal(sw, 0x8);
    sw = input_map_switch_key(&m, WK_LETTER('E'), sw);
    assert_int_equal(sw, 0x0);
    assert_int_equal(input_map_switch_key(&m, WK_F(3), 0), 0x10);
    assert_int_equal(input_map_switch_key(&m, WK_F(4), 0), 0x2);
    assert_int_equal(input_map_switch_key(&m, WK_LETTER('Q'), 0), 0); /* no fast gear */
    assert_int_equal(input_map_switch_key(&m, WK_LETTER('W'), 0x10), 0x10);
    win_input in;
    memset(&in, 0, sizeof in);
    in.gamepad = 1;
    in.pad_pressed[2] = 1;  /* x */
    in.pad_pressed[11] = 1; /* up */
    assert_int_equal(input_map_switch_pad(&m, &in, 0), 0x14);
    memset(in.pad_pressed, 0, sizeof in.pad_pressed);
    in.pad_pressed[7] = 1; /* start */
    in.pad_pressed[1] = 1; /* b: halt */
    assert_int_equal(input_map_switch_pad(&m, &in, 0), 0x3);
    free(s);
    s = load("s0-tower-lift.json"); /* the tower's hoist has a fast gear, one chart, no deck */
    input_map_build(&m, s, 0, NULL, err, sizeof err);
    assert_int_equal(input_map_switch_key(&m, WK_LETTER('Q'), 0), 0x20);
    assert_int_equal(input_map_switch_key(&m, WK_LETTER('E'), 0), 0);
    assert_int_equal(input_map_switch_key(&m, WK_F(3), 0), 0);
    memset(&in, 0, sizeof in);
    in.gamepad = 1;
    in.pad_pressed[0] = 1; /* a */
    assert_int_equal(input_map_switch_pad(&m, &in, 0x20), 0);
    free(s);
}

/* docs/operating.md, "Gamepad": the horn sounds while RB is held (GLFW's right bumper,
 * button 5 of its gamepad state), as while Space is; a mapping file moves it ("horn": "ls",
 * button 9) or, leaving it out, has none; without a gamepad the buttons count for nothing. */
static void test_the_gamepads_horn_button_sounds_the_horn_while_held(void **state)
{
    (void)state;
    scenario *s = load("s0-tower-lift.json");
    input_map m;
    char err[256], path[512];
    snprintf(path, sizeof path, "%s/data/input/gamepad.json", CRANE_SOURCE_DIR);
    const char *files[2] = {NULL, path}; /* the built-in mapping and the shipped file */
    for (int f = 0; f < 2; f++) {
        input_map_build(&m, s, 0, files[f], err, sizeof err);
        assert_string_equal(err, "");
        win_input in;
        memset(&in, 0, sizeof in);
        assert_int_equal(input_map_horn(&m, &in), 0);
        in.down[WK_SPACE] = 1;
        assert_int_equal(input_map_horn(&m, &in), 1);
        in.down[WK_SPACE] = 0;
        in.gamepad = 1;
        for (int b = 0; b < 15; b++) {
            memset(in.pad_buttons, 0, sizeof in.pad_buttons);
            in.pad_buttons[b] = 1;
            assert_int_equal(input_map_horn(&m, &in), b == 5); /* RB alone */
        }
        in.pad_buttons[5] = 1;
        in.gamepad = 0; /* a stale button state of an unplugged pad */
        assert_int_equal(input_map_horn(&m, &in), 0);
        assert_non_null(strstr(m.help, "Pad RB    the horn, while held"));
    }
    char tmp[] = "/tmp/crane-pad-XXXXXX";
    int fd = mkstemp(tmp);
    assert_int_ge(fd, 0);
    FILE *fp = fdopen(fd, "w");
    fputs("{\"halt\": \"b\", \"horn\": \"ls\"}", fp);
    fclose(fp);
    input_map_build(&m, s, 0, tmp, err, sizeof err);
    win_input in;
    memset(&in, 0, sizeof in);
    in.gamepad = 1;
    in.pad_buttons[9] = 1; /* ls */
    assert_int_equal(input_map_horn(&m, &in), 1);
    in.pad_buttons[9] = 0;
    in.pad_buttons[5] = 1; /* rb: no longer the horn */
    assert_int_equal(input_map_horn(&m, &in), 0);
    fp = fopen(tmp, "w");
    fputs("{\"halt\": \"b\"}", fp); /* no horn button */
    fclose(fp);
    input_map_build(&m, s, 0, tmp, err, sizeof err);
    remove(tmp);
    for (int b = 0; b < 15; b++)
        in.pad_buttons[b] = 1;
    assert_int_equal(input_map_horn(&m, &in), 0);
    assert_null(strstr(m.help, "the horn"));
    free(s);
}

static void test_png_round_trips(void **state)
{
    (void)state;
    enum { w = 300, h = 250 }; /* > 65535 bytes: several stored blocks */
    uint8_t *rgb = malloc(w * h * 3);
    assert_non_null(rgb);
    for (int i = 0; i < w * h * 3; i++)
        rgb[i] = (uint8_t)(i * 7 + i / 3);
    char path[] = "/tmp/crane-png-XXXXXX";
    int fd = mkstemp(path);
    assert_int_ge(fd, 0);
    assert_int_equal(gfx_png_write(path, rgb, w, h, 1), 0);
    uint8_t *back = NULL;
    int bw = 0, bh = 0;
    assert_int_equal(gfx_png_read(path, &back, &bw, &bh), 0);
    remove(path);
    assert_int_equal(bw, w);
    assert_int_equal(bh, h);
    for (int y = 0; y < h; y++) /* bottom-up in, top row first out */
        assert_memory_equal(back + (size_t)y * w * 3, rgb + (size_t)(h - 1 - y) * w * 3, w * 3);
    free(rgb);
    free(back);
}

static void test_projection_puts_the_look_at_point_in_the_centre(void **state)
{
    (void)state;
    vantage_def vp;
    memset(&vp, 0, sizeof vp);
    vp.position = v3(10, -8, 1.7);
    vp.look_at = v3(20, 0, 2);
    gfx_camera c = gfx_camera_vantage(&vp, 0, 0);
    gfx_mat4 m = gfx_camera_viewproj(&c, 16.0 / 9.0);
    double x, y;
    assert_int_equal(gfx_project(&m, vp.look_at, 1280, 720, &x, &y), 1);
    assert_near(x, 640, 0.5);
    assert_near(y, 360, 0.5);
    /* a point above it is higher in the picture (smaller y) */
    assert_int_equal(gfx_project(&m, v3(20, 0, 4), 1280, 720, &x, &y), 1);
    assert_lt(y, 360);
    /* behind the camera: not projected */
    assert_int_equal(gfx_project(&m, v3(0, -16, 1.7), 1280, 720, &x, &y), 0);
}

/* 1 when the help names key as a key: "NAME" standing alone ("  F5 - F8", "Shift+C",
 * "Right / Left"), with the modifier when one is needed. */
static int help_names(const char *help, const char *mod, const char *name)
{
    char want[48];
    snprintf(want, sizeof want, "%s%s", mod, name);
    size_t n = strlen(want);
    for (const char *p = strstr(help, want); p; p = strstr(p + 1, want)) {
        char before = p == help ? ' ' : p[-1], after = p[n];
        if ((before == ' ' || before == '+' || before == '\n' || (mod[0] && before != '+')) &&
            (after == ' ' || after == '\n' || after == '\0'))
            return 1;
    }
    return 0;
}

/* Whether some row binding key for role (with these modifiers) names it in help: a range
 * row ("1 - 9", "F5 - F8") names its first and last key. */
static int help_has_key(const char *help, const input_binding *b, int key)
{
    const char *mod = b->flags & IB_CTRL ? "Ctrl+" : b->flags & IB_SHIFT ? "Shift+" : "";
    if (help_names(help, mod, input_key_name(key)))
        return 1;
    int ranged = b->key != b->key_hi && ((b->key >= WK_0 && b->key_hi <= WK_9) ||
                                         (b->key >= WK_F1 && b->key_hi <= WK_F1 + 11));
    return ranged && help_names(help, mod, input_key_name(b->key)) &&
           help_names(help, "", input_key_name(b->key_hi));
}

/* F1's help lists every key: for each role, every key code with and without Shift and Ctrl
 * (and an instructor's in a replay) that the binding table the window dispatches on gives an
 * action is named in the help it writes; so is every lever key of the operator's crane
 * (s0's tower, s4's crawler, s5's knuckle boom), the switch keys the crane has, and every
 * key that gives the signal person a signal. */
static void test_the_help_lists_every_bound_key(void **state)
{
    (void)state;
    static const int roles[4] = {ROLE_OPERATOR, ROLE_SIGNAL, ROLE_INSTRUCTOR, ROLE_OBSERVER};
    static const char *const files[3] = {"s0-tower-lift.json", "s4-lr1600-capacity.json",
                                         "s5-knuckle-heave.json"};
    static char help[8192];
    int checked = 0;
    for (int f = 0; f < 3; f++)
        for (int r = 0; r < 4; r++) {
            scenario *s = load(files[f]);
            static input_map m;
            char err[256];
            input_map_build(&m, s, 0, NULL, err, sizeof err);
            input_help_build(help, sizeof help, roles[r], &m);
            assert_int_le((long)strlen(help), (long)sizeof help - 2); /* nothing cut off */
            for (int key = 0; key < WK__COUNT; key++)
                for (int mods = 0; mods < 4; mods++)
                    for (int replay = 0; replay < 2; replay++) {
                        const input_binding *b;
                        int act =
                            input_action_for_key(key, mods & 1, mods & 2, roles[r], replay, &b);
                        if (!b)
                            continue;
                        checked++;
                        if (!help_has_key(help, b, key))
                            print_error("role %d (%s): key %s (mods %d, replay %d, action %d) "
                                        "is bound but not in the help:\n%s\n",
                                        roles[r], files[f], input_key_name(key), mods, replay, act,
                                        help);
                        assert_int_equal(help_has_key(help, b, key), 1);
                    }
            if (roles[r] == ROLE_OPERATOR) {
                for (int i = 0; i < m.n; i++) {
                    assert_int_equal(help_names(help, "", input_key_name(m.k[i].key_pos)), 1);
                    assert_int_equal(help_names(help, "", input_key_name(m.k[i].key_neg)), 1);
                    checked += 2;
                }
                static const int sw_keys[4] = {WK_LETTER('E'), WK_LETTER('Q'), WK_F1 + 2,
                                               WK_F1 + 3};
                for (int k = 0; k < 4; k++)
                    if (input_map_switch_key(&m, sw_keys[k], 0) != 0) {
                        assert_int_equal(help_names(help, "", input_key_name(sw_keys[k])), 1);
                        checked++;
                    }
            }
            if (roles[r] == ROLE_SIGNAL)
                for (int key = 0; key < WK__COUNT; key++)
                    if (input_signal_for_key(key) >= 0) {
                        assert_int_equal(help_names(help, "", input_key_name(key)), 1);
                        checked++;
                    }
            free(s);
        }
    printf("help: %d bound keys (role, key, modifiers) checked against the help\n", checked);
    assert_int_gt(checked, 300);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_crawler_keys_follow_seed_004),
        cmocka_unit_test(test_tower_keys_drive_slew_trolley_and_hoist),
        cmocka_unit_test(test_gamepad_dead_zone_and_triggers),
        cmocka_unit_test(test_broken_gamepad_file_is_refused_with_its_offset),
        cmocka_unit_test(test_signal_keys_give_osha_signals),
        cmocka_unit_test(test_switch_keys_and_buttons_follow_the_operating_page),
        cmocka_unit_test(test_the_gamepads_horn_button_sounds_the_horn_while_held),
        cmocka_unit_test(test_png_round_trips),
        cmocka_unit_test(test_projection_puts_the_look_at_point_in_the_centre),
        cmocka_unit_test(test_the_help_lists_every_bound_key),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
