/*
 * test_render_deductions.c: the replay view's D list of deductions, checked through the
 * windowed client's picture and its screenshot's JSON. A real crane-server runs
 * tests/integration/data/debrief-lift.json twice as fast as real time with a recording; the
 * headless crew of test_debrief (the operator's quick-lift.script grazes the lamp post and
 * runs through the first STOP, the signal person gives debrief-signals.script) flies it to
 * completion; the server is stopped, which closes the recording and writes its debrief. The
 * debrief's rows (number, replay time, step) are the reference. A second crane-server hosts
 * the recording (--replay); a windowed instructor presses D (the list opens), Down and Enter
 * (the replay seeks to the second deduction), and takes its screenshot: the list's panel at
 * the top right has its header and one line per deduction of the debrief, the second line
 * in the selection's blue, and the timeline's playhead at the second deduction's step.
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

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define DATA CRANE_SOURCE_DIR "/tests/integration/data"
#define IMG_DIR CRANE_RENDER_OUT
#define W 960
#define H 540
#define MAX_DED 16

typedef struct {
    it_fixture it; /* the folder and the live server, it.srv */
    it_server replay;
    char data[400], rec[800];
    unsigned long long step[MAX_DED]; /* the debrief's deductions, in its order */
    int n_ded;
    uint64_t first, last; /* the replay's steps, as its status gives them */
} fixture;

/* The one recording in DATA/recordings. */
static int find_recording(fixture *f)
{
    char dir[500];
    snprintf(dir, sizeof dir, "%s/recordings", f->data);
    DIR *d = opendir(dir);
    if (!d)
        return -1;
    int found = 0;
    struct dirent *de;
    while ((de = readdir(d)) != NULL) {
        size_t n = strlen(de->d_name);
        if (n > 5 && strcmp(de->d_name + n - 5, ".crec") == 0) {
            snprintf(f->rec, sizeof f->rec, "%s/%s", dir, de->d_name);
            found++;
        }
    }
    closedir(d);
    return found == 1 ? 0 : -1;
}

/* The debrief's deduction rows: <tr class="deduction"><td>N</td><td>TIME</td><td>STEP</td>. */
static int read_debrief(fixture *f)
{
    char html[900];
    snprintf(html, sizeof html, "%.*s.html", (int)(strlen(f->rec) - 5), f->rec);
    if (!it_file_wait_for(html, "</html>", 120))
        return -1;
    char *text = it_read_file(html, NULL);
    if (!text)
        return -1;
    const char *tag = "<tr class=\"deduction\"><td>";
    for (const char *p = strstr(text, tag); p && f->n_ded < MAX_DED; p = strstr(p + 1, tag)) {
        int num = 0;
        char when[32];
        unsigned long long step = 0;
        if (sscanf(p + strlen(tag), "%d</td><td>%31[^<]</td><td>%llu", &num, when, &step) != 3 ||
            num != f->n_ded + 1)
            break;
        f->step[f->n_ded++] = step;
    }
    free(text);
    return f->n_ded;
}

/* The replay's first and last steps, read as its instructor through the client core; the
 * seat is free again for the window afterwards. */
static int read_steps(fixture *f)
{
    char err[512];
    cl_client *cl = NULL;
    if (cl_client_create(&(cl_config){.host = "127.0.0.1",
                                      .port = f->replay.port,
                                      .code = it_server_code(&f->replay, "instructor", NULL),
                                      .name = "setup",
                                      .welcome_timeout_s = 60,
                                      .snapshot_timeout_s = 60},
                         &cl, err, sizeof err) != 0)
        return -1;
    const msg_replay_status *rs = NULL;
    double t0 = it_now();
    while (!rs && it_now() - t0 < 60.0) {
        cl_client_service(cl, 10);
        if (cl_client_state(cl) == CL_STATE_JOINED)
            rs = cl_client_replay_status(cl, NULL);
    }
    if (rs) {
        f->first = rs->first_step;
        f->last = rs->last_step;
    }
    cl_client_disconnect(cl, 500);
    cl_client_destroy(cl);
    if (!rs || !it_file_wait_for(f->replay.err_path, "disconnected", 30.0))
        return -1;
    return f->last > f->first ? 0 : -1;
}

/* The live lift, its recording and debrief, and the replay server: 0 or -1. */
static int prepare(fixture *f)
{
    mkdir(IMG_DIR, 0755);
    snprintf(f->data, sizeof f->data, "%s/data", f->it.dir);
    char err[512];
    snprintf(err, sizeof err, "%s/live.err", f->it.dir);
    const char *args[] = {
        "--scenario", DATA "/debrief-lift.json", "--data-dir", f->data, "--time-scale", "2", NULL};
    if (it_server_start(&f->it.ps, &f->it.srv, args, err, 30.0) != 0)
        return -1;
    const char *op = it_server_code(&f->it.srv, "operator", "TC1");
    const char *sig = it_server_code(&f->it.srv, "signal", NULL);
    const char *sargs[] = {"--duration",   "40", "--script", DATA "/debrief-signals.script",
                           "--time-scale", "2",  NULL};
    const char *oargs[] = {"--duration",   "40", "--script", DATA "/quick-lift.script",
                           "--time-scale", "2",  NULL};
    pid_t oper = it_client_start(&f->it.ps, f->it.srv.port, op, "operator", f->it.dir, oargs);
    pid_t ground = it_client_start(&f->it.ps, f->it.srv.port, sig, "ground", f->it.dir, sargs);
    if (oper <= 0 || ground <= 0)
        return -1;
    /* the operator leaves when the lift is complete (or at its duration) */
    if (it_wait(&f->it.ps, oper, 90.0) != 0 || !it_file_wait_for(err, "event", 1)) {
        fprintf(stderr, "the live lift did not end well; see %s\n", f->it.dir);
        return -1;
    }
    it_wait(&f->it.ps, ground, 60.0);
    if (it_server_stop(&f->it.ps, &f->it.srv, 60.0) != 0 || find_recording(f) != 0) {
        fprintf(stderr, "no recording in %s\n", f->data);
        return -1;
    }
    if (read_debrief(f) < 2) {
        fprintf(stderr, "the debrief of %s has fewer than two deductions\n", f->rec);
        return -1;
    }
    for (int i = 0; i < f->n_ded; i++)
        fprintf(stderr, "debrief: deduction %d at step %llu\n", i + 1, f->step[i]);
    snprintf(err, sizeof err, "%s/replay.err", f->it.dir);
    const char *rargs[] = {"--replay", f->rec, "--no-record", NULL};
    if (it_server_start(&f->it.ps, &f->replay, rargs, err, 30.0) != 0 || read_steps(f) != 0)
        return -1;
    fprintf(stderr, "replay: steps %llu..%llu\n", (unsigned long long)f->first,
            (unsigned long long)f->last);
    return 0;
}

static int setup(void **state)
{
    fixture *f = it_fixture_open(sizeof *f, "render-deductions");
    if (!f || prepare(f) != 0) {
        it_fixture_destroy(f); /* cmocka runs no teardown after a failed set-up */
        return -1;
    }
    *state = f;
    return 0;
}

/* Colour bands, written down here from what an instructor should see. */
static int is_panel(const uint8_t *c) /* the list's opaque panel: near black */
{
    return c[0] < 40 && c[1] < 40 && c[2] < 45;
}

static int is_text(const uint8_t *c) /* lettering on it */
{
    return c[0] > 110 || c[1] > 110 || c[2] > 110;
}

static int is_white(const uint8_t *c) /* the playhead */
{
    return c[0] > 215 && c[1] > 215 && c[2] > 215;
}

static int is_blue(const uint8_t *c) /* the selected row */
{
    return c[2] > 200 && c[1] > 140 && c[0] < 140;
}

static void test_the_d_list_shows_the_deductions_and_enter_seeks_to_one(void **state)
{
    fixture *f = *state;
    if (!rk_have_xdotool()) {
        fprintf(stderr, "SKIP: xdotool is not installed (scripts/deps.sh)\n");
        skip();
    }
    const char *code = it_server_code(&f->replay, "instructor", NULL);
    assert_non_null(code);
    char bin[512], conn[64], size[32], png[512], err[600], json[600];
    it_bin(bin, sizeof bin, "crane-client");
    snprintf(conn, sizeof conn, "127.0.0.1:%u", (unsigned)f->replay.port);
    snprintf(size, sizeof size, "%dx%d", W, H);
    snprintf(png, sizeof png, "%s/replay-deductions.png", IMG_DIR);
    snprintf(err, sizeof err, "%s.err", png);
    snprintf(json, sizeof json, "%s.json", png);
    const char *argv[] = {bin,      "--connect", conn,       "--code",   code,
                          "--name", "inst",      "--size",   size,       "--msaa",
                          "0",      "--mute",    "--camera", "overview", "--screenshot",
                          png,      "--after",   "8",        NULL};
    pid_t p = it_spawn(&f->it.ps, argv, NULL, err);
    assert_int_gt(p, 0);
    assert_int_equal(it_file_wait_for(err, "joined session", 60), 1);
    it_sleep(2.0); /* the first snapshots and the replay's marks */
    rk_press(p, "d Down Return");
    int st = it_wait(&f->it.ps, p, 120.0);
    if (st != 0)
        fprintf(stderr, "the windowed instructor exited with %d; see %s\n", st, err);
    assert_int_equal(st, 0);

    rk_image s = {0};
    assert_int_equal(gfx_png_read(png, &s.rgb, &s.w, &s.h), 0);
    /* the list: 300 px wide, 16 px from the right edge, its header at y 60 */
    int x0 = W - 316, x1 = W - 16, first[32];
    int bottom = 60 + 20 * f->n_ded + 6; /* the last row's baseline and its descenders */
    int n = rk_lines(&s, x0, x1, 44, bottom, 6, is_text, first, 32);
    for (int i = 0; i < n; i++)
        fprintf(stderr, "  list line %d at y=%d\n", i, first[i]);
    assert_int_equal(n, 1 + f->n_ded); /* the header and one line per deduction */
    int sel[8];
    int n_sel = rk_lines(&s, x0, x1, 44, bottom, 6, is_blue, sel, 8);
    assert_int_equal(n_sel, 1);
    assert_int_equal(sel[0], first[2]); /* the second deduction is selected */
    /* the panel behind it, from its header down past the last row: its left strip */
    int panel = 0;
    for (int y = first[0]; y <= bottom; y++)
        panel += is_panel(rk_px(&s, x0 - 4, y));
    assert_int_equal(panel, bottom - first[0] + 1);
    /* the replay sought to the second deduction: the timeline's white playhead is at its
     * step's place on the bar (within 3 px) */
    float bx, by, bw, bh;
    hud_timeline_rect(s.w, s.h, &bx, &by, &bw, &bh);
    int best_x = -1, best = 0;
    for (int x = (int)bx; x < (int)(bx + bw); x++) {
        int k = 0;
        for (int y = (int)by + 2; y < (int)(by + bh) - 2; y++)
            k += is_white(rk_px(&s, x, y));
        if (k > best) {
            best = k;
            best_x = x;
        }
    }
    double want_x = bx + (double)(f->step[1] - f->first) / (double)(f->last - f->first) * bw;
    fprintf(stderr, "playhead at x=%d, deduction 2 at x=%.1f\n", best_x, want_x);
    assert_in_range(best_x, (int)(want_x - 3), (int)(want_x + 3));
    free(s.rgb);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_d_list_shows_the_deductions_and_enter_seeks_to_one),
    };
    return cmocka_run_group_tests(tests, setup, it_fixture_teardown);
}
