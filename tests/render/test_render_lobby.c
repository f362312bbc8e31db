/*
 * test_render_lobby.c: the admin's lobby of the windowed client, driven by real key presses
 * (xdotool under the test's Xvfb) against a real crane-server with the project's scenario
 * library (--scenarios scenarios/) and a session already running (--scenario, session 1).
 *
 * The test first reads the library itself through the client core (ICMD_LIST_SCENARIOS as
 * the admin), the reference the picture is checked against. Then a windowed admin joins the
 * lobby with --screenshot, and the keys Down, Enter open a session of the library's second
 * file (the server says which file it opened: it must be that one), J watches it, PgDn
 * three times and Enter observe session 1 (the picker stops at the lowest listed session:
 * three steps down from session 2 must not ask for session -1), PgUp three times and Enter
 * come back to session 2 (the highest, not "session 5 of 2"). The client's own stderr says
 * which sessions it joined.
 *
 * A second window stays in the lobby and takes its screenshot there (a lobby client once
 * never took its --screenshot, as that waited for a session's first snapshot, and never
 * exited). In its picture, after Down: the lobby's dark panel over the whole window (the
 * scene does not show through), exactly one yellow (selected) line, the second of
 * the library's lines counted from the white header, and as many text lines in the
 * library's column as the library has files.
 * No wall-clock upper bounds: every wait is long and only guards against a hang.
 */
#define _POSIX_C_SOURCE 200809L
#include "client.h"
#include "gfx_local.h"
#include "harness.h"

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"
#include "render_keys.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define LIBRARY CRANE_SOURCE_DIR "/scenarios"
#define SCENARIO CRANE_SOURCE_DIR "/scenarios/s0-tower-lift.json"
#define IMG_DIR CRANE_RENDER_OUT
#define ADMIN "ADMIN42"
#define W 960
#define H 540

typedef struct {
    it_fixture it;    /* the folder and the server */
    int n_lib;        /* the library as the server lists it */
    char second[256]; /* its second file */
    int xdotool;      /* xdotool is installed (scripts/deps.sh) */
} fixture;

/* The library the server lists to its admin, read through the client core. */
static int read_library(fixture *f)
{
    char err[512];
    cl_client *cl = NULL;
    if (cl_client_create(&(cl_config){.host = "127.0.0.1",
                                      .port = f->it.srv.port,
                                      .code = ADMIN,
                                      .name = "setup",
                                      .welcome_timeout_s = 60,
                                      .snapshot_timeout_s = 60},
                         &cl, err, sizeof err) != 0) {
        fprintf(stderr, "setup client: %s\n", err);
        return -1;
    }
    int asked = 0;
    double t0 = it_now();
    while (it_now() - t0 < 60.0 && f->n_lib == 0) {
        cl_client_service(cl, 10);
        if (cl_client_state(cl) == CL_STATE_JOINED && !asked) {
            msg_instructor m = {.cmd = ICMD_LIST_SCENARIOS, .crane = -1};
            asked = cl_client_send_instructor(cl, &m) == 0;
        }
        const msg_scenario_list *lib = cl_client_scenarios(cl, NULL);
        if (lib->n >= 2) {
            f->n_lib = lib->n;
            snprintf(f->second, sizeof f->second, "%s", lib->e[1].file);
        }
    }
    cl_client_disconnect(cl, 500);
    cl_client_destroy(cl);
    return f->n_lib >= 2 ? 0 : -1;
}

static int setup(void **state)
{
    fixture *f = it_fixture_open(sizeof *f, "render-lobby");
    if (!f)
        return -1;
    mkdir(IMG_DIR, 0755);
    f->xdotool = rk_have_xdotool();
    const char *args[] = {"--scenario", SCENARIO,       "--scenarios", LIBRARY,
                          "--codes",    "admin=" ADMIN, "--no-record", NULL};
    if (it_fixture_serve(&f->it, args, 30.0) != 0) {
        it_fixture_destroy(f);
        return -1;
    }
    if (read_library(f) != 0) {
        fprintf(stderr, "the server listed no library of two files or more\n");
        it_fixture_destroy(f);
        return -1;
    }
    fprintf(stderr, "library: %d files, the second %s\n", f->n_lib, f->second);
    *state = f;
    return 0;
}

/* Starts a windowed admin named name; its stderr goes to err (out, n). */
static pid_t admin_window(fixture *f, const char *name, const char *png, const char *after,
                          char *err, size_t n)
{
    char bin[512], conn[64], size[32];
    it_bin(bin, sizeof bin, "crane-client");
    snprintf(conn, sizeof conn, "127.0.0.1:%u", (unsigned)f->it.srv.port);
    snprintf(size, sizeof size, "%dx%d", W, H);
    snprintf(err, n, "%s.err", png);
    const char *argv[] = {
        bin,      "--connect", conn,     "--code",       ADMIN, "--name",  name,  "--size", size,
        "--msaa", "0",         "--mute", "--screenshot", png,   "--after", after, NULL};
    pid_t p = it_spawn(&f->it.ps, argv, NULL, err);
    assert_int_gt(p, 0);
    return p;
}

/* Colour bands, written down here from what an admin should see (docs/operating.md). */
static int is_yellow(const uint8_t *c) /* the selected file */
{
    return c[0] > 220 && c[1] > 170 && c[1] < 235 && c[2] < 130;
}

static int is_white(const uint8_t *c) /* the header */
{
    return c[0] > 235 && c[1] > 235 && c[2] > 235;
}

static int is_text(const uint8_t *c) /* any lettering on the lobby's dark panel */
{
    return c[0] > 90 || c[1] > 90 || c[2] > 90;
}

static int is_panel(const uint8_t *c) /* the lobby's opaque panel: near black, bluish */
{
    return c[0] < 40 && c[1] < 40 && c[2] < 45;
}

/* The first join of the session in a client's stderr ("joined session N as ..."). */
static int joined(const char *err, int session, double timeout_s)
{
    char needle[64];
    snprintf(needle, sizeof needle, "joined session %d as", session);
    return it_file_wait_for(err, needle, timeout_s);
}

static void
test_the_lobby_opens_a_library_session_and_the_picker_stops_at_real_sessions(void **state)
{
    fixture *f = *state;
    if (!f->xdotool) {
        fprintf(stderr, "SKIP: xdotool is not installed (scripts/deps.sh)\n");
        skip();
    }
    char png[512], err[600], needle[400];
    snprintf(png, sizeof png, "%s/lobby-admin.png", IMG_DIR);
    /* --after is long: the keys and the joins happen before it */
    pid_t p = admin_window(f, "adm", png, "60", err, sizeof err);
    assert_int_equal(it_file_wait_for(f->it.srv.err_path, "'adm' joined as the admin (lobby)", 60),
                     1);
    assert_int_equal(joined(err, 0, 60), 1);
    it_sleep(2.0); /* the library's list arrives (asked on the lobby's first frame) */
    rk_press(p, "Down Return");
    snprintf(needle, sizeof needle, "session 2: opened from %s/%s by adm", LIBRARY, f->second);
    assert_int_equal(it_file_wait_for(f->it.srv.err_path, needle, 30), 1);
    it_sleep(1.0); /* the session's info (its join codes) reaches the lobby */
    rk_press(p, "j");
    assert_int_equal(joined(err, 2, 30), 1);
    it_sleep(3.0); /* the instructor's session list (asked every 2 s) */
    rk_press(p, "Next Next Next Return");
    assert_int_equal(joined(err, 1, 30), 1);
    it_sleep(3.0);
    rk_press(p, "Prior Prior Prior Return");
    /* joined session 2 a second time: its line after the join of session 1 */
    double t0 = it_now();
    int twice = 0;
    while (!twice && it_now() - t0 < 30.0) {
        char *text = it_read_file(err, NULL);
        const char *one = text ? strstr(text, "joined session 1 as") : NULL;
        twice = one && strstr(one, "joined session 2 as") != NULL;
        free(text);
        if (!twice)
            it_sleep(0.2);
    }
    assert_int_equal(twice, 1);
    assert_int_equal(it_file_wait_for(f->it.srv.err_path, "session -1", 0.1), 0);
    it_term(p);
    it_wait(&f->it.ps, p, 30.0);
}

static void test_a_lobby_window_takes_its_screenshot_and_shows_the_library(void **state)
{
    fixture *f = *state;
    char png[512], err[600];
    snprintf(png, sizeof png, "%s/lobby-library.png", IMG_DIR);
    pid_t p = admin_window(f, "lobbyshot", png, f->xdotool ? "6" : "3", err, sizeof err);
    if (f->xdotool) {
        assert_int_equal(joined(err, 0, 60), 1);
        it_sleep(2.0); /* the library's list arrives */
        rk_press(p, "Down");
    }
    int st = it_wait(&f->it.ps, p, 60.0);
    if (st != 0)
        fprintf(stderr, "the lobby window exited with %d; see %s\n", st, err);
    assert_int_equal(st, 0);
    rk_image s = {0};
    assert_int_equal(gfx_png_read(png, &s.rgb, &s.w, &s.h), 0);
    assert_int_equal(s.w, W);
    assert_int_equal(s.h, H);
    int head[8], sel[8], text[64];
    /* nothing of the scene shows through: the bottom rows, below every line, are the panel */
    int panel = 0;
    for (int y = H - 60; y < H; y++)
        for (int x = 0; x < W; x++)
            panel += is_panel(rk_px(&s, x, y));
    assert_int_equal(panel, 60 * W);
    /* the header: white text across the top */
    int n_head = rk_lines(&s, 20, 400, 10, 60, 8, is_white, head, 8);
    assert_int_equal(n_head, 1);
    /* the library: its lines in the file-name column, below the header */
    int lib_top = head[0] + 20, lib_bottom = lib_top + 22 * f->n_lib + 4;
    int n_text = rk_lines(&s, 20, 200, lib_top, lib_bottom, 8, is_text, text, 64);
    fprintf(stderr, "header at y=%d; %d text lines from y=%d to %d (library %d)\n", head[0], n_text,
            lib_top, lib_bottom, f->n_lib);
    for (int i = 0; i < n_text; i++)
        fprintf(stderr, "  line %d at y=%d\n", i, text[i]);
    assert_int_equal(n_text, f->n_lib);
    int n_sel = rk_lines(&s, 20, 400, 10, H - 1, 8, is_yellow, sel, 8);
    assert_int_equal(n_sel, 1);
    /* Down chose the second file; without xdotool the first stays chosen */
    assert_int_equal(sel[0], text[f->xdotool ? 1 : 0]);
    free(s.rgb);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(
            test_the_lobby_opens_a_library_session_and_the_picker_stops_at_real_sessions),
        cmocka_unit_test(test_a_lobby_window_takes_its_screenshot_and_shows_the_library),
    };
    return cmocka_run_group_tests(tests, setup, it_fixture_teardown);
}
