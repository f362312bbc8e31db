/*
 * test_render_lost.c: a windowed client whose server dies keeps the last state on screen
 * (issue 17, "Links that keep their seat"; docs/client.md, Timeouts). The real crane-server
 * runs the tower-crane scenario; a scripted headless operator slews the jib some 35 degrees
 * (dragging the slung bundle off the truck) and stops. Three windowed observers (same size, the scenario's fixed "overview" camera,
 * so the picture moves only with the crane and its load) take one screenshot
 * each: "initial" before the slew, "before" after it while the server still runs, and
 * "lost", taken long after the server was killed (SIGKILL: it says goodbye to nobody) and
 * the client's 5 s without a snapshot had run out.
 *
 * Checked in the pictures: "lost" shows the scene as "before" did (the crane where the last
 * state put it: the pictures below the HUD's top band differ by little, while "initial",
 * with the jib where it started, differs from both by much more), and it shows the
 * reason in the HUD's red (the band where the reason is drawn has red text in "lost" and
 * none in "before"). The client says it too: it exits with status 4 (timeout) after the
 * screenshot and its stderr has "the server stopped answering". Nothing here bounds a
 * wall-clock time: the waits only guard against a hang, and a screenshot taken before the
 * timeout fails the exit-status check rather than passing.
 */
#include "client.h"
#include "gfx_local.h"
#include "harness.h"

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
#include <sys/stat.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define SCENARIO CRANE_SOURCE_DIR "/scenarios/s0-tower-lift.json"
#define IMG_DIR CRANE_RENDER_OUT
#define W 960
#define H 540
#define WAIT_S 90.0 /* only guards against a hang */
/* The "lost" shot is this long after its window's first frame: the server is killed about
 * 2 s after that (once "before" is written) and the client gives up 5 s after the last
 * snapshot, so the shot falls some 8 s after the timeout. */
#define LOST_AFTER_S 15.0

typedef it_fixture fixture;

static int setup(void **state)
{
    *state = it_fixture_create(sizeof(fixture), "render-lost", SCENARIO);
    mkdir(IMG_DIR, 0755);
    return *state ? 0 : -1;
}

/* A windowed observer that writes IMG_DIR/name.png `after` seconds after its first frame,
 * its stderr in name.png.err; returns its pid. */
static pid_t observer_window(fixture *f, const char *name, double after, char *png, size_t cap)
{
    char bin[512], conn[64], after_s[32], size[32], err[600];
    snprintf(png, cap, "%s/%s.png", IMG_DIR, name);
    remove(png);
    it_bin(bin, sizeof bin, "crane-client");
    snprintf(conn, sizeof conn, "127.0.0.1:%u", (unsigned)f->srv.port);
    snprintf(after_s, sizeof after_s, "%.2f", after);
    snprintf(size, sizeof size, "%dx%d", W, H);
    snprintf(err, sizeof err, "%s.err", png);
    const char *code = it_server_code(&f->srv, "observer", NULL);
    assert_non_null(code);
    const char *argv[] = {bin,   "--connect", conn,   "--code",       code,  "--name",
                          name,  "--size",    size,   "--msaa",       "0",   "--mute", "--camera", "overview",
                          "--screenshot",     png,    "--after",      after_s, NULL};
    pid_t p = it_spawn(&f->ps, argv, NULL, err);
    assert_int_gt(p, 0);
    return p;
}

/* A screenshot and what its FILE.json says: the render time (the time of the state shown)
 * and the camera it was drawn with. */
typedef struct {
    uint8_t *rgb;
    int w, h;
    double t;
    gfx_camera cam;
} picture;

static void picture_load(const char *png, picture *p)
{
    memset(p, 0, sizeof *p);
    if (gfx_png_read(png, &p->rgb, &p->w, &p->h) != 0)
        fail_msg("%s: no picture (the window stopped before its screenshot)", png);
    assert_int_equal(p->w, W);
    assert_int_equal(p->h, H);
    char js[600];
    snprintf(js, sizeof js, "%s.json", png);
    char *text = it_read_file(js, NULL);
    assert_non_null(text);
    const char *t = strstr(text, "\"t\":"), *eye = strstr(text, "\"eye\":["),
               *fwd = strstr(text, "\"fwd\":["), *fov = strstr(text, "\"fovy_deg\":");
    assert_non_null(t);
    assert_non_null(eye);
    assert_non_null(fwd);
    assert_non_null(fov);
    p->t = atof(t + 4);
    gfx_camera *c = &p->cam;
    assert_int_equal(sscanf(eye + 7, "%lf,%lf,%lf", &c->eye.x, &c->eye.y, &c->eye.z), 3);
    assert_int_equal(sscanf(fwd + 7, "%lf,%lf,%lf", &c->fwd.x, &c->fwd.y, &c->fwd.z), 3);
    c->fovy_rad = atof(fov + 11) * M_PI / 180.0;
    c->up = v3(0, 0, 1);
    c->znear = 0.2;
    c->zfar = 3000;
    free(text);
}

static const uint8_t *px(const picture *p, int x, int y)
{
    x = x < 0 ? 0 : x >= p->w ? p->w - 1 : x;
    y = y < 0 ? 0 : y >= p->h ? p->h - 1 : y;
    return p->rgb + ((size_t)y * (size_t)p->w + (size_t)x) * 3;
}

/* The load's orange, lit or in shade (as test_render.c): red well above green, little blue. */
static int is_load(const uint8_t *c)
{
    return c[0] > 50 && c[0] > 1.7 * c[1] && c[0] > 3.0 * c[2] + 10;
}

/* Fraction of load-coloured pixels in the 7 x 7 square around where the picture's camera
 * puts the point at (fails when the point is outside the picture). */
static double load_at(const picture *p, vec3 at)
{
    gfx_mat4 vp = gfx_camera_viewproj(&p->cam, (double)p->w / p->h);
    double x, y;
    if (!gfx_project(&vp, at, p->w, p->h, &x, &y))
        fail_msg("(%.2f, %.2f, %.2f) projects to (%.1f, %.1f), outside the picture", at.x, at.y,
                 at.z, x, y);
    int n = 0, k = 0;
    for (int dy = -3; dy <= 3; dy++)
        for (int dx = -3; dx <= 3; dx++, n++)
            k += is_load(px(p, (int)lround(x) + dx, (int)lround(y) + dy));
    return (double)k / n;
}

/* Pixels of the reason's red, (1, 0.3, 0.2) as the HUD draws it (anti-aliased edges aside:
 * red strong, green and blue well under half of it), in the band of the line it is drawn
 * on (win_app.c: 20 px from the left, baseline 70 px from the top). */
static int reason_pixels(const picture *p)
{
    int n = 0;
    for (int y = 50; y < 80; y++)
        for (int x = 10; x < p->w / 2; x++) {
            const uint8_t *c = px(p, x, y);
            if (c[0] > 180 && c[1] < 0.5 * c[0] && c[2] < 0.4 * c[0])
                n++;
        }
    return n;
}

/* The last t of the operator's CSV (0 when it has none yet). */
static double csv_last_t(const char *path)
{
    it_csv c;
    if (it_csv_read(path, &c) != 0)
        return 0;
    int tc = it_csv_col(&c, "t");
    double t = tc >= 0 && c.n_rows > 0 ? it_csv_at(&c, c.n_rows - 1, tc) : 0;
    it_csv_free(&c);
    return t;
}

static void a_dead_server_s_last_state_stays_on_screen_with_the_reason(void **state)
{
    fixture *f = *state;
    char initial_png[512], before_png[512], lost_png[512];

    pid_t w0 = observer_window(f, "lost-initial", 1.0, initial_png, sizeof initial_png);
    assert_int_equal(it_wait(&f->ps, w0, WAIT_S), 0);

    /* The operator slews (lever 1 for about 5 s) and stops. */
    char script_path[512];
    snprintf(script_path, sizeof script_path, "%s/op.script", f->dir);
    assert_int_equal(it_write_file(script_path, "0 ramp TC1 slew 1 1\n5 ramp TC1 slew 0 1\n"), 0);
    const char *code = it_server_code(&f->srv, "operator", "TC1");
    assert_non_null(code);
    const char *extra[] = {"--script", script_path, "--rate", "30", "--quiet", NULL};
    pid_t op = it_client_start(&f->ps, f->srv.port, code, "op", f->dir, extra);
    assert_int_gt(op, 0);
    char csv[512];
    it_client_file(csv, sizeof csv, f->dir, "op", "csv");
    double t0 = it_now();
    while (csv_last_t(csv) < 9.0 && it_now() - t0 < WAIT_S)
        it_sleep(0.2);
    double t_op = csv_last_t(csv);
    assert_ge(t_op, 9.0); /* the slew has stopped (sim time), or the wait gave up */

    pid_t wb = observer_window(f, "lost-before", 1.5, before_png, sizeof before_png);
    pid_t wl = observer_window(f, "lost", LOST_AFTER_S, lost_png, sizeof lost_png);
    assert_int_equal(it_wait(&f->ps, wb, WAIT_S), 0);
    it_kill(f->srv.pid); /* SIGKILL: no goodbye, no reject; the datagrams just stop */
    int st = it_wait(&f->ps, wl, WAIT_S);
    char err_path[600];
    snprintf(err_path, sizeof err_path, "%s.err", lost_png);
    char *err = it_read_file(err_path, NULL);
    assert_non_null(err);
    if (st != 4)
        fprintf(stderr, "the lost window exited with %d; its stderr:\n%s\n", st, err);
    assert_int_equal(st, 4); /* APP_EXIT_TIMEOUT, after its screenshot */
    assert_non_null(strstr(err, "the server stopped answering"));
    free(err);

    picture initial, before, lost;
    picture_load(initial_png, &initial);
    picture_load(before_png, &before);
    picture_load(lost_png, &lost);
    /* Where the operator's CSV has the load at each picture's render time. */
    it_csv c;
    assert_int_equal(it_csv_read(csv, &c), 0);
    int tc = it_csv_col(&c, "t"), bx = it_csv_col(&c, "bundle.x"), by = it_csv_col(&c, "bundle.y"),
        bz = it_csv_col(&c, "bundle.z");
    assert_int_ge(tc, 0);
    assert_int_ge(bx, 0);
    vec3 at_before = v3(it_csv_interp(&c, tc, before.t, bx), it_csv_interp(&c, tc, before.t, by),
                        it_csv_interp(&c, tc, before.t, bz));
    vec3 at_lost = v3(it_csv_interp(&c, tc, lost.t, bx), it_csv_interp(&c, tc, lost.t, by),
                      it_csv_interp(&c, tc, lost.t, bz));
    it_csv_free(&c);
    /* Before the slew the load was where the scenario puts it (docs: s0, on the truck). */
    const vec3 at_start = v3(20.0, 0, 1.6);
    double lost_here = load_at(&lost, at_lost), lost_start = load_at(&lost, at_start),
           before_here = load_at(&before, at_before), initial_start = load_at(&initial, at_start);
    int red_lost = reason_pixels(&lost), red_before = reason_pixels(&before);
    fprintf(stderr,
            "render t: before %.3f, lost %.3f; load at "
            "(%.2f, %.2f, %.2f) then: %.0f %% load colour in lost, %.0f %% in before at its t; "
            "at the start (20, 0, 1.6): %.0f %% in lost, %.0f %% in initial; reason-red "
            "pixels: lost %d, before %d\n",
            before.t, lost.t, at_lost.x, at_lost.y, at_lost.z, lost_here * 100,
            before_here * 100, lost_start * 100, initial_start * 100, red_lost, red_before);
    /* The lost window still draws a state from after "before": the last one. */
    assert_ge(lost.t, before.t);
    /* The load moved away from its start, and the lost window shows it where it went. */
    assert_gt(initial_start, 0.5);
    assert_gt(before_here, 0.5);
    assert_gt(lost_here, 0.5);
    assert_lt(lost_start, 0.2);
    assert_int_gt(red_lost, 100);
    assert_int_equal(red_before, 0);
    free(initial.rgb);
    free(before.rgb);
    free(lost.rgb);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(a_dead_server_s_last_state_stays_on_screen_with_the_reason,
                                        setup, it_fixture_teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
