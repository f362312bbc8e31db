/*
 * test_render_crew.c: what the crew's windows show of what happens to the others, through
 * the windowed client's pictures under Xvfb against a real crane-server on
 * tests/integration/data/quick-lift.json (issue 18):
 *   - a late joiner's catch-up: a headless operator flies the quick lift (four times faster
 *     than real time) while a headless signal person signals, the operator leaves at the
 *     lift's completion, and a windowed operator who joins afterwards shows at once, with
 *     no signal given since, the signal in force on its banner (the motion signal's blue)
 *     and two green lines in its messages (the target set before the join, the task
 *     complete);
 *   - the fault keys of a windowed instructor (xdotool key presses): F7 (the LMI out of
 *     service, hidden from the crew) leaves the windowed operator's LMI panel without the
 *     LMI FAILED frame and its messages without a fault line, while the instructor's own
 *     messages have one; Ctrl+F7 (the same fault announced) puts the magenta LMI FAILED
 *     frame on the operator's panel and a fault line in its messages;
 *   - the horn: a headless operator's script turns the horn switch on; the windowed signal
 *     person's and instructor's screens show the amber HORN line under the signal banner's
 *     place, and did not before the operator joined;
 *   - on s1-tandem-beam (cranes A and B) the windowed signal person's Tab chooses the crane
 *     the next signals go to: all, A, B, all again, as the server's log of the relayed
 *     signals says (" to A" in b), and the cyan SIGNALS TO line under the banner's place is
 *     as wide for A as for B and some 40 px narrower than for ALL CRANES.
 * The windows take their pictures with F12 (crane-shot-N.png in their working folder, the
 * test's folder) when the server's log says the event has happened, so no picture depends
 * on how long a start-up took. The colour bands and regions are written down here from
 * docs/operating.md, not taken from the client's colour functions; the regions come from
 * the HUD's layout functions (hud_signal_banner_rect, hud_capacity_bar_rect).
 * No wall-clock upper bounds: every wait only guards against a hang.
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

#define DATA CRANE_SOURCE_DIR "/tests/integration/data"
#define W 800
#define H 540
#define WAIT_S 60.0

typedef it_fixture fixture;

static int start(void **state, const char *name, const char *time_scale)
{
    const char *args[] = {
        "--scenario", DATA "/quick-lift.json", "--no-record", "--time-scale", time_scale, NULL};
    fixture *f = calloc(1, sizeof *f);
    if (!f || it_fixture_start(f, name, args) != 0) {
        free(f);
        return -1;
    }
    *state = f;
    return 0;
}

static int setup_fast(void **state)
{
    return start(state, "render-crew-fast", "4");
}

static int setup_real(void **state)
{
    return start(state, "render-crew", "1");
}

static int setup_tandem(void **state)
{
    const char *args[] = {"--scenario", CRANE_SOURCE_DIR "/scenarios/s1-tandem-beam.json",
                          "--no-record", NULL};
    fixture *f = calloc(1, sizeof *f);
    if (!f || it_fixture_start(f, "render-crew-tandem", args) != 0) {
        free(f);
        return -1;
    }
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    it_fixture_destroy(*state);
    return 0;
}

/* The key presses need xdotool; without it the case is skipped with a message. */
static void need_xdotool(void)
{
    if (!rk_have_xdotool()) {
        fprintf(stderr, "SKIP: xdotool is not installed (scripts/deps.sh)\n");
        skip();
    }
}

/* Writes DIR/NAME.script; its path goes to path. */
static void write_script(const fixture *f, const char *name, const char *text, char *path, size_t n)
{
    snprintf(path, n, "%s/%s.script", f->dir, name);
    FILE *s = fopen(path, "w");
    assert_non_null(s);
    fputs(text, s);
    assert_int_equal(fclose(s), 0);
}

/* Occurrences of needle in the file (0 when it cannot be read). */
static int count_in(const char *path, const char *needle)
{
    char *text = it_read_file(path, NULL);
    int n = 0;
    for (const char *p = text ? strstr(text, needle) : NULL; p; p = strstr(p + 1, needle))
        n++;
    free(text);
    return n;
}

/* Waits until the server's log has needle at least n times. */
static void wait_log(fixture *f, const char *needle, int n)
{
    double t0 = it_now();
    while (count_in(f->srv.err_path, needle) < n && it_now() - t0 < WAIT_S)
        it_sleep(0.05);
    if (count_in(f->srv.err_path, needle) < n) {
        it_file_print_tail(f->srv.err_path, 2000);
        fail_msg("the server's log has \"%s\" fewer than %d times", needle, n);
    }
}

/* A windowed client of role (crane TC1 for an operator) whose working folder is the test's
 * folder (its F12 pictures go there) and whose stderr is DIR/NAME.err; returns its pid once
 * it has joined. */
static pid_t windowed(fixture *f, const char *role, const char *name)
{
    char bin[512], conn[64], size[32], err[600];
    it_bin(bin, sizeof bin, "crane-client");
    snprintf(conn, sizeof conn, "127.0.0.1:%u", (unsigned)f->srv.port);
    snprintf(size, sizeof size, "%dx%d", W, H);
    snprintf(err, sizeof err, "%s/%s.err", f->dir, name);
    const char *code = it_server_code(&f->srv, role, strcmp(role, "operator") == 0 ? "TC1" : NULL);
    assert_non_null(code);
    const char *argv[] = {bin,      "--connect", conn,     "--code", code,     "--name", name,
                          "--size", size,        "--msaa", "0",      "--mute", NULL};
    pid_t p = rk_spawn_in(&f->ps, f->dir, argv, err);
    assert_int_gt(p, 0);
    it_assert_file_wait_for(err, "joined session", WAIT_S);
    return p;
}

/* Presses F12 in the window of pid (its picture number n) and loads the picture; keeps a
 * copy named after the window and the moment beside the other render images. */
static void shoot(fixture *f, pid_t pid, const char *name, int n, rk_image *img)
{
    char err[600];
    snprintf(err, sizeof err, "%s/%s.err", f->dir, name);
    rk_shoot(pid, f->dir, err, n, img);
    char keep[1200];
    mkdir(CRANE_RENDER_OUT, 0755);
    snprintf(keep, sizeof keep, "cp '%s/crane-shot-%d.png' '%s/crew-%s-%d.png'", f->dir, n,
             CRANE_RENDER_OUT, name, n);
    if (system(keep) != 0)
        fprintf(stderr, "could not keep a copy of picture %d of %s\n", n, name);
    assert_int_equal(img->w, W);
    assert_int_equal(img->h, H);
}

static void quit(fixture *f, pid_t pid)
{
    rk_press(pid, "Escape");
    int st = it_wait(&f->ps, pid, WAIT_S);
    assert_int_equal(st, 0);
}

/* Colour bands, from docs/operating.md. */
static int is_motion_blue(const uint8_t *c) /* the banner of a motion signal */
{
    return c[2] > 150 && c[0] < 60 && c[1] < 130;
}

/* The messages' colours by their ratios, which a glyph's edge blended with the dark line
 * behind it moves towards grey, never into another message's band. */
static int is_green_text(const uint8_t *c) /* "set", "complete": green */
{
    return c[1] > 200 && c[0] < 0.45 * c[1] && c[2] < 0.55 * c[1];
}

static int is_fault_text(const uint8_t *c) /* a fault: red-orange (a deadman's is oranger) */
{
    return c[0] > 200 && c[1] > 0.3 * c[0] && c[1] < 0.5 * c[0] && c[2] < 0.3 * c[0];
}

static int is_magenta(const uint8_t *c) /* the LMI FAILED frame */
{
    return c[0] > 100 && c[0] < 180 && c[2] > 100 && c[2] < 180 && c[1] < 60;
}

static int is_amber(const uint8_t *c) /* the HORN line */
{
    return c[0] > 220 && c[1] > 150 && c[1] < 220 && c[2] < 100;
}

/* The message lines of one colour in the bottom-left messages area (below the LMI panel):
 * the first 230 px of each line, left of where the load stands in these views (its orange
 * is the fault's). */
static int message_lines(const rk_image *s, int (*band)(const uint8_t *))
{
    int first[16];
    float bx, by, bw, bh;
    hud_capacity_bar_rect(s->w, s->h, &bx, &by, &bw, &bh);
    int n = rk_lines(s, 8, 230, (int)(by + 90), s->h - 1, 6, band, first, 16);
    for (int i = 0; i < n; i++)
        fprintf(stderr, "  message line at y=%d\n", first[i]);
    return n;
}

/* Pixels of the LMI FAILED frame's colour where the state word stands, under the bar. */
static int failed_frame_pixels(const rk_image *s)
{
    float bx, by, bw, bh;
    hud_capacity_bar_rect(s->w, s->h, &bx, &by, &bw, &bh);
    int k = 0;
    for (int y = (int)(by + bh); y < (int)(by + bh + 36); y++)
        for (int x = (int)(bx + bw * 0.5f); x < (int)(bx + bw); x++)
            k += is_magenta(rk_px(s, x, y));
    return k;
}

static void test_a_late_joiner_sees_the_signal_in_force_and_the_task_done(void **state)
{
    fixture *f = *state;
    need_xdotool();
    char sp[512];
    /* SWING_LEFT last, after the bundle is set: a motion signal stands until the next */
    write_script(f, "ground", "1 signal HOIST\n16 signal SWING_LEFT\n120 end\n", sp, sizeof sp);
    const char *op = it_server_code(&f->srv, "operator", "TC1");
    const char *sig = it_server_code(&f->srv, "signal", NULL);
    assert_non_null(op);
    assert_non_null(sig);
    const char *oargs[] = {"--time-scale", "4", "--script", DATA "/quick-lift.script", NULL};
    /* the signal person stays on after the completion (--linger) to give its last signal */
    const char *sargs[] = {"--time-scale", "4", "--script", sp, "--linger", "60", NULL};
    pid_t oper = it_client_start(&f->ps, f->srv.port, op, "operator", f->dir, oargs);
    pid_t ground = it_client_start(&f->ps, f->srv.port, sig, "ground", f->dir, sargs);
    assert_int_gt(oper, 0);
    assert_int_gt(ground, 0);
    wait_log(f, "complete a=bundle b=pad_set", 1);
    wait_log(f, "signal a=ground b=SWING_LEFT", 1);
    /* the headless operator leaves at the lift's completion: its seat is free again */
    assert_int_equal(it_wait(&f->ps, oper, WAIT_S), 0);

    pid_t late = windowed(f, "operator", "late");
    rk_press(late, "F2"); /* the whole log: the joins and a deduction follow the catch-up's */
    rk_image img;
    shoot(f, late, "late", 1, &img);
    /* nothing was signalled since the join: whatever the banner says, catch-up put there */
    assert_int_equal(count_in(f->srv.err_path, " signal a=ground"), 2);
    float bx, by, bw, bh;
    hud_signal_banner_rect(img.w, img.h, &bx, &by, &bw, &bh);
    int corners = 0;
    for (int i = 0; i < 4; i++) {
        int x = (int)(bx + (i % 2 ? bw - 10 : 10)), y = (int)(by + (i / 2 ? bh - 4 : 6));
        corners += is_motion_blue(rk_px(&img, x, y));
    }
    fprintf(stderr, "banner: %d of 4 corners in a motion signal's blue\n", corners);
    assert_int_equal(corners, 4);
    /* the pad set before the join, and the task complete */
    assert_int_equal(message_lines(&img, is_green_text), 2);
    free(img.rgb);
    quit(f, late);
}

static void test_hidden_faults_stay_off_the_crews_screen_and_announced_ones_show(void **state)
{
    fixture *f = *state;
    need_xdotool();
    pid_t oper = windowed(f, "operator", "op");
    pid_t inst = windowed(f, "instructor", "inst");
    rk_image img;
    shoot(f, oper, "op", 1, &img);
    int frame0 = failed_frame_pixels(&img);
    fprintf(stderr, "before any fault: %d LMI FAILED frame pixels\n", frame0);
    assert_int_equal(frame0, 0);
    free(img.rgb);

    rk_press(inst, "F7"); /* the LMI out of service, hidden from the crew */
    wait_log(f, " fault a=TC1 b=lmi_fail", 1);
    it_sleep(0.5); /* the event's way to the windows (loopback: a few ms) */
    shoot(f, oper, "op", 2, &img);
    int frame1 = failed_frame_pixels(&img);
    fprintf(stderr, "hidden fault, operator: %d LMI FAILED frame pixels\n", frame1);
    assert_int_equal(frame1, 0);
    assert_int_equal(message_lines(&img, is_fault_text), 0);
    free(img.rgb);
    shoot(f, inst, "inst", 1, &img);
    fprintf(stderr, "hidden fault, instructor:\n");
    assert_int_equal(message_lines(&img, is_fault_text), 1); /* "(hidden from the crew)" */
    free(img.rgb);

    rk_press(inst, "ctrl+F7"); /* the same fault, announced */
    wait_log(f, " fault a=TC1 b=lmi_fail", 2);
    it_sleep(0.5);
    shoot(f, oper, "op", 3, &img);
    int frame2 = failed_frame_pixels(&img);
    fprintf(stderr, "announced fault, operator: %d LMI FAILED frame pixels\n", frame2);
    assert_int_gt(frame2, 200); /* a frame some 100 x 26 px round the words */
    assert_int_equal(message_lines(&img, is_fault_text), 1);
    free(img.rgb);
    quit(f, oper);
    quit(f, inst);
}

/* The amber lines just under the signal banner's place. */
static int horn_lines(const rk_image *s)
{
    float bx, by, bw, bh;
    hud_signal_banner_rect(s->w, s->h, &bx, &by, &bw, &bh);
    int first[4];
    return rk_lines(s, (int)bx, (int)(bx + bw), (int)(by + bh), (int)(by + bh + 26), 4, is_amber,
                    first, 4);
}

static void
test_the_operators_horn_shows_on_the_signal_persons_and_instructors_screens(void **state)
{
    fixture *f = *state;
    need_xdotool();
    pid_t sigp = windowed(f, "signal", "ground");
    pid_t inst = windowed(f, "instructor", "instructor");
    rk_image img;
    shoot(f, sigp, "ground", 1, &img);
    assert_int_equal(horn_lines(&img), 0); /* no operator yet, no horn */
    free(img.rgb);
    shoot(f, inst, "instructor", 1, &img);
    assert_int_equal(horn_lines(&img), 0);
    free(img.rgb);

    char sp[512];
    write_script(f, "horn", "0.2 switch TC1 horn on\n120 end\n", sp, sizeof sp);
    const char *op = it_server_code(&f->srv, "operator", "TC1");
    assert_non_null(op);
    const char *oargs[] = {"--script", sp, NULL};
    assert_int_gt(it_client_start(&f->ps, f->srv.port, op, "operator", f->dir, oargs), 0);
    wait_log(f, " horn a=TC1 b=on", 1);
    it_sleep(0.5);
    shoot(f, sigp, "ground", 2, &img);
    fprintf(stderr, "signal person: %d horn line(s)\n", horn_lines(&img));
    assert_int_equal(horn_lines(&img), 1);
    free(img.rgb);
    shoot(f, inst, "instructor", 2, &img);
    fprintf(stderr, "instructor: %d horn line(s)\n", horn_lines(&img));
    assert_int_equal(horn_lines(&img), 1);
    free(img.rgb);
    quit(f, sigp);
    quit(f, inst);
}

static int is_cyan(const uint8_t *c) /* the SIGNALS TO line */
{
    return c[2] > 200 && c[1] > 180 && c[0] < 0.6 * c[1];
}

/* The width in pixels of the cyan line under the banner's place (0: none). */
static int signal_to_width(const rk_image *s)
{
    float bx, by, bw, bh;
    hud_signal_banner_rect(s->w, s->h, &bx, &by, &bw, &bh);
    int x0 = s->w, x1 = -1;
    for (int y = (int)(by + bh); y < (int)(by + bh + 24); y++)
        for (int x = (int)bx; x < (int)(bx + bw); x++)
            if (is_cyan(rk_px(s, x, y))) {
                x0 = x < x0 ? x : x0;
                x1 = x > x1 ? x : x1;
            }
    return x1 >= x0 ? x1 - x0 + 1 : 0;
}

/* s1-tandem-beam has cranes A and B: the signal person's Tab goes all -> A -> B -> all, each
 * HOIST after it goes where the server's log says (" to A" in the relayed signal's b), and
 * the line under the banner's place says which: "ALL CRANES" is wider than "A" and "B". */
static void test_the_signal_persons_tab_chooses_the_crane_the_signals_go_to(void **state)
{
    fixture *f = *state;
    need_xdotool();
    pid_t sigp = windowed(f, "signal", "lead");
    rk_image img;
    int width[4];
    static const char *const want[4] = {"b=HOIST value", "b=HOIST to A value", "b=HOIST to B value",
                                        "b=HOIST value"};
    for (int i = 0; i < 4; i++) {
        if (i > 0)
            rk_press(sigp, "Tab");
        rk_press(sigp, "h");
        wait_log(f, want[i], i == 3 ? 2 : 1);
        shoot(f, sigp, "lead", i + 1, &img);
        width[i] = signal_to_width(&img);
        fprintf(stderr, "after %d Tab: the SIGNALS TO line is %d px wide\n", i, width[i]);
        free(img.rgb);
    }
    assert_int_equal(count_in(f->srv.err_path, " signal a=lead"), 4);
    assert_int_gt(width[1], 0);
    assert_int_gt(width[0] - width[1], 40); /* "ALL CRANES" against "A" */
    assert_int_gt(width[3] - width[2], 40);
    assert_in_range(width[2], width[1] - 3, width[1] + 3); /* "A" and "B" */
    quit(f, sigp);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(
            test_a_late_joiner_sees_the_signal_in_force_and_the_task_done, setup_fast, teardown),
        cmocka_unit_test_setup_teardown(
            test_hidden_faults_stay_off_the_crews_screen_and_announced_ones_show, setup_real,
            teardown),
        cmocka_unit_test_setup_teardown(
            test_the_operators_horn_shows_on_the_signal_persons_and_instructors_screens, setup_real,
            teardown),
        cmocka_unit_test_setup_teardown(
            test_the_signal_persons_tab_chooses_the_crane_the_signals_go_to, setup_tandem,
            teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
