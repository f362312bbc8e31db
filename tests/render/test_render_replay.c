/*
 * test_render_replay.c: the replay timeline of the windowed client, checked through its
 * pictures. crane-sim records the default tower lift (scenarios/s0-tower-lift.json with its
 * script) into a temporary folder; crane-server hosts that recording as a replay session
 * (--replay, after one live session of the same scenario). The test itself joins the
 * replay as its instructor through the client core, seeks to 40 % of the recording and
 * sets 4x, and leaves; then the windowed crane-client joins as the instructor and takes a
 * screenshot under Xvfb and llvmpipe (CTest runs this inside xvfb-run). In the picture:
 *   - the timeline's bar is where hud_timeline_rect() puts it: its played part (left of the
 *     playhead) a light steel grey, the rest a dark neutral grey, each checked against a
 *     colour band written here, not against the drawing code's colours;
 *   - the playhead is white at (step - first) / (last - first) of the bar;
 *   - every signal mark is blue and the completion mark green at the x that the same ratio
 *     gives for the steps crane-sim's own event log names (not the server's marks);
 *   - PAUSED is written in yellow at the right end;
 * and the live session's instructor window has no timeline (no blue marks along that row).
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

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define SCENARIO CRANE_SOURCE_DIR "/scenarios/s0-tower-lift.json"
#define SCRIPT CRANE_SOURCE_DIR "/scenarios/s0-tower-lift.script"
#define IMG_DIR CRANE_RENDER_OUT
#define W 960
#define H 540
#define MAX_EVENTS 64

typedef struct {
    it_fixture it; /* the folder and the server */
    char rec[512];
    it_event ev[MAX_EVENTS]; /* crane-sim's own event log of the recorded run */
    int n_ev;
} fixture;

static int setup(void **state)
{
    fixture *f = it_fixture_open(sizeof *f, "render-replay");
    if (!f)
        return -1;
    mkdir(IMG_DIR, 0755);
    char bin[512], events[512], out[512], err[512];
    it_bin(bin, sizeof bin, "crane-sim");
    snprintf(f->rec, sizeof f->rec, "%s/lift.crec", f->it.dir);
    snprintf(events, sizeof events, "%s/sim.jsonl", f->it.dir);
    snprintf(out, sizeof out, "%s/sim.out", f->it.dir);
    snprintf(err, sizeof err, "%s/sim.err", f->it.dir);
    const char *argv[] = {bin,    SCENARIO,   "--script", SCRIPT, "--record",
                          f->rec, "--events", events,     NULL};
    pid_t p = it_spawn(&f->it.ps, argv, out, err);
    if (p < 0 || it_wait(&f->it.ps, p, 120.0) != 0) {
        fprintf(stderr, "crane-sim did not record; see %s\n", err);
        it_fixture_destroy(f);
        return -1;
    }
    f->n_ev = it_read_events(events, f->ev, MAX_EVENTS);
    const char *args[] = {"--scenario", SCENARIO, "--replay", f->rec, "--no-record", NULL};
    if (f->n_ev <= 0 || it_fixture_serve(&f->it, args, 30.0) != 0) {
        it_fixture_destroy(f);
        return -1;
    }
    *state = f;
    return 0;
}

/* The code of a role's seat in one session. */
static const char *seat_code(const fixture *f, uint32_t session, const char *role)
{
    for (int i = 0; i < f->it.srv.n_seats; i++)
        if (f->it.srv.seats[i].session == session && strcmp(f->it.srv.seats[i].role, role) == 0)
            return f->it.srv.seats[i].code;
    return NULL;
}

/* Services cl until the newest replay status satisfies want (or 60 s pass); returns it. */
static const msg_replay_status *wait_status(cl_client *cl, uint64_t step, float speed)
{
    double t0 = it_now();
    while (it_now() - t0 < 60.0) {
        cl_client_service(cl, 10);
        const msg_replay_status *rs = cl_client_replay_status(cl, NULL);
        if (cl_client_state(cl) == CL_STATE_JOINED && rs &&
            (step == UINT64_MAX || (rs->step == step && rs->speed == speed && !rs->playing)))
            return rs;
        assert_int_le(cl_client_state(cl), CL_STATE_JOINED);
    }
    fail_msg("no replay status as wanted");
    return NULL;
}

typedef struct {
    uint64_t first, last, step;
    double dt;
} where;

/* Joins the replay session as its instructor through the client core, seeks to 40 % of the
 * recording at 4x (paused, as a replay starts), checks its marks against crane-sim's log,
 * and leaves, freeing the seat for the window. */
static where prepare_replay(fixture *f, uint32_t session)
{
    char err[512];
    cl_client *cl = NULL;
    assert_int_equal(cl_client_create(&(cl_config){.host = "127.0.0.1",
                                                   .port = f->it.srv.port,
                                                   .code = seat_code(f, session, "instructor"),
                                                   .name = "setup",
                                                   .welcome_timeout_s = 60,
                                                   .snapshot_timeout_s = 60},
                                      &cl, err, sizeof err),
                     0);
    const msg_replay_status *rs = wait_status(cl, UINT64_MAX, 0);
    where w = {.first = rs->first_step, .last = rs->last_step, .dt = rs->dt};
    fprintf(stderr, "replay: steps %llu..%llu, dt %.6f s\n", (unsigned long long)w.first,
            (unsigned long long)w.last, w.dt);
    assert_cmp(w.last, >, w.first + 1000);
    w.step = w.first + (uint64_t)llround(0.4 * (double)(w.last - w.first));
    msg_instructor m = {.cmd = ICMD_SEEK, .session_id = session, .arg = w.step};
    assert_int_equal(cl_client_send_instructor(cl, &m), 0);
    m = (msg_instructor){.cmd = ICMD_SPEED, .session_id = session, .speed = 4.0f};
    assert_int_equal(cl_client_send_instructor(cl, &m), 0);
    wait_status(cl, w.step, 4.0f);
    /* the server's marks include every step crane-sim logged a signal or the completion at */
    const msg_replay_marks *mk = cl_client_replay_marks(cl);
    for (int i = 0; i < f->n_ev; i++) {
        if (strcmp(f->ev[i].type, "signal") != 0 && strcmp(f->ev[i].type, "complete") != 0)
            continue;
        int found = 0;
        for (int k = 0; k < mk->n; k++)
            found |= mk->m[k].step == f->ev[i].tick;
        if (!found)
            fail_msg("no mark at step %u, where crane-sim logged a %s", f->ev[i].tick,
                     f->ev[i].type);
    }
    cl_client_disconnect(cl, 500);
    cl_client_destroy(cl);
    it_assert_file_wait_for(f->it.srv.err_path, "'setup'", 30.0);
    it_assert_file_wait_for(f->it.srv.err_path, "disconnected", 30.0);
    return w;
}

/* Starts a windowed instructor of a session and waits for its screenshot. */
static void shoot(fixture *f, uint32_t session, const char *png)
{
    char bin[512], conn[64], size[32], err[600];
    it_bin(bin, sizeof bin, "crane-client");
    snprintf(conn, sizeof conn, "127.0.0.1:%u", (unsigned)f->it.srv.port);
    snprintf(size, sizeof size, "%dx%d", W, H);
    snprintf(err, sizeof err, "%s.err", png);
    const char *code = seat_code(f, session, "instructor");
    assert_non_null(code);
    const char *argv[] = {bin,        "--connect",    conn, "--code",  code,  "--name",
                          "inst",     "--size",       size, "--msaa",  "0",   "--camera",
                          "overview", "--screenshot", png,  "--after", "2.5", NULL};
    pid_t p = it_spawn(&f->it.ps, argv, NULL, err);
    assert_int_gt(p, 0);
    int st = it_wait(&f->it.ps, p, 180.0);
    if (st != 0)
        fprintf(stderr, "windowed instructor exited with %d; see %s\n", st, err);
    assert_int_equal(st, 0);
}

typedef struct {
    uint8_t *rgb;
    int w, h;
} image;

static const uint8_t *px(const image *s, int x, int y)
{
    x = x < 0 ? 0 : x >= s->w ? s->w - 1 : x;
    y = y < 0 ? 0 : y >= s->h ? s->h - 1 : y;
    return s->rgb + ((size_t)y * (size_t)s->w + (size_t)x) * 3;
}

/* Colour bands, written down here from what an instructor should see. */
static int is_track(const uint8_t *c) /* the unplayed bar: dark neutral grey */
{
    int mx = c[0] > c[1] ? (c[0] > c[2] ? c[0] : c[2]) : (c[1] > c[2] ? c[1] : c[2]);
    int mn = c[0] < c[1] ? (c[0] < c[2] ? c[0] : c[2]) : (c[1] < c[2] ? c[1] : c[2]);
    return mn >= 45 && mx <= 110 && mx - mn <= 30;
}
static int is_played(const uint8_t *c) /* the played part: a lighter steel grey, bluish */
{
    int l = (c[0] + c[1] + c[2]) / 3;
    return l >= 110 && l <= 190 && c[2] >= c[0] && c[2] - c[0] <= 50;
}
static int is_white(const uint8_t *c)
{
    return c[0] > 215 && c[1] > 215 && c[2] > 215;
}
static int is_blue(const uint8_t *c) /* a signal */
{
    return c[2] > 170 && c[0] < 100 && c[2] > c[1] + 50;
}
static int is_green(const uint8_t *c) /* the completion */
{
    return c[1] > 150 && c[0] < 100 && c[2] < 110;
}
static int is_yellow(const uint8_t *c) /* PAUSED */
{
    return c[0] > 200 && c[1] > 170 && c[2] < 100;
}

/* How many pixels of a band in columns x-r..x+r of the rows y0..y1. */
static int count(const image *s, double x, int r, int y0, int y1, int (*band)(const uint8_t *))
{
    int n = 0;
    for (int y = y0; y <= y1; y++)
        for (int dx = -r; dx <= r; dx++)
            n += band(px(s, (int)lround(x) + dx, y));
    return n;
}

static double step_x(const where *w, double step, float bx, float bw)
{
    return bx + (step - (double)w->first) / (double)(w->last - w->first) * bw;
}

/* x positions of the bar's steps that are at least 10 px from every logged event and
 * from the playhead, in (lo, hi) of the bar's fraction. */
static int quiet_spots(const fixture *f, const where *w, float bx, float bw, double lo, double hi,
                       double *out, int max)
{
    int n = 0;
    double hx = step_x(w, (double)w->step, bx, bw);
    for (double fr = lo; fr < hi && n < max; fr += 0.01) {
        double x = bx + fr * bw;
        int ok = fabs(x - hx) >= 10;
        for (int i = 0; i < f->n_ev && ok; i++)
            ok = fabs(x - step_x(w, (double)f->ev[i].tick, bx, bw)) >= 10;
        if (ok)
            out[n++] = x;
    }
    return n;
}

static void test_the_replay_timeline_shows_the_playhead_and_the_marks(void **state)
{
    fixture *f = *state;
    /* session 1 is the live one (--scenario), session 2 the replay */
    where w = prepare_replay(f, 2);
    char png[512], live_png[512];
    snprintf(png, sizeof png, "%s/replay-timeline.png", IMG_DIR);
    snprintf(live_png, sizeof live_png, "%s/replay-live-no-timeline.png", IMG_DIR);
    shoot(f, 2, png);

    image s;
    assert_int_equal(gfx_png_read(png, &s.rgb, &s.w, &s.h), 0);
    assert_int_equal(s.w, W);
    assert_int_equal(s.h, H);
    float bx, by, bw, bh;
    hud_timeline_rect(s.w, s.h, &bx, &by, &bw, &bh);
    int ym = (int)(by + bh * 0.5f), y0 = (int)by + 2, y1 = (int)(by + bh) - 2;
    fprintf(stderr, "bar %.0f,%.0f %.0fx%.0f\n", bx, by, bw, bh);
    assert_cmp(bw, >, 0.8f * W);
    assert_cmp(by, >, H - 80);
    assert_cmp(by + bh, <, H);

    /* the bar: played left of the playhead, the dark track right of it */
    double spots[100];
    int n = quiet_spots(f, &w, bx, bw, 0.02, 0.38, spots, 100);
    assert_int_ge(n, 5);
    for (int i = 0; i < n; i++) {
        const uint8_t *c = px(&s, (int)lround(spots[i]), ym);
        if (!is_played(c))
            fprintf(stderr, "played part at x %.0f: %u %u %u\n", spots[i], c[0], c[1], c[2]);
        assert_true(is_played(c));
    }
    n = quiet_spots(f, &w, bx, bw, 0.42, 0.99, spots, 100);
    assert_int_ge(n, 10);
    for (int i = 0; i < n; i++) {
        const uint8_t *c = px(&s, (int)lround(spots[i]), ym);
        if (!is_track(c))
            fprintf(stderr, "track at x %.0f: %u %u %u\n", spots[i], c[0], c[1], c[2]);
        assert_true(is_track(c));
    }

    /* the playhead at 40 %: white over the bar's height, and not 20 px beside it */
    double hx = step_x(&w, (double)w.step, bx, bw);
    int white = count(&s, hx, 2, y0, y1, is_white);
    fprintf(stderr, "playhead at x %.1f: %d white pixels\n", hx, white);
    assert_int_ge(white, y1 - y0 + 1);
    assert_int_equal(count(&s, hx + 20, 2, y0, y1, is_white), 0);

    /* the marks: each logged signal blue, the completion green, at its step's x */
    int signals = 0, completes = 0;
    for (int i = 0; i < f->n_ev; i++) {
        int sig = strcmp(f->ev[i].type, "signal") == 0;
        int done = strcmp(f->ev[i].type, "complete") == 0;
        double x = step_x(&w, (double)f->ev[i].tick, bx, bw);
        /* leave out those the playhead or a mark of another kind may cover */
        int alone = fabs(x - hx) > 8;
        for (int k = 0; k < f->n_ev; k++)
            if (strcmp(f->ev[k].type, f->ev[i].type) != 0 &&
                fabs(step_x(&w, (double)f->ev[k].tick, bx, bw) - x) < 6)
                alone = 0;
        if (!(sig || done) || !alone)
            continue;
        int k = count(&s, x, 2, y0, y1, sig ? is_blue : is_green);
        fprintf(stderr, "%s at step %u -> x %.1f: %d pixels in its colour\n", f->ev[i].type,
                f->ev[i].tick, x, k);
        assert_int_ge(k, y1 - y0 + 1);
        /* and the bar 8 px beside it is not in that colour */
        int right = count(&s, x + 8, 0, y0, y1, sig ? is_blue : is_green);
        int left = count(&s, x - 8, 0, y0, y1, sig ? is_blue : is_green);
        if (right != 0 && left != 0)
            fail_msg("8 px either side of the mark at x %.1f: %d and %d pixels in its colour, "
                     "want 0 on one side",
                     x, left, right);
        signals += sig;
        completes += done;
    }
    assert_int_ge(signals, 4);
    assert_int_equal(completes, 1);

    /* PAUSED in yellow in the top row's right end */
    int yellow = 0;
    for (int y = (int)by - 34; y < (int)by - 10; y++)
        for (int x = (int)(bx + bw) - 110; x < (int)(bx + bw); x++)
            yellow += is_yellow(px(&s, x, y));
    fprintf(stderr, "PAUSED: %d yellow pixels\n", yellow);
    assert_int_gt(yellow, 40);
    free(s.rgb);

    /* the live session's window: no timeline, so no blue marks along that row */
    shoot(f, 1, live_png);
    image l;
    assert_int_equal(gfx_png_read(live_png, &l.rgb, &l.w, &l.h), 0);
    int blue = 0;
    for (int x = (int)bx; x < (int)(bx + bw); x++)
        blue += is_blue(px(&l, x, ym));
    fprintf(stderr, "live session: %d blue pixels along the bar's row\n", blue);
    assert_int_lt(blue, 3);
    free(l.rgb);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_the_replay_timeline_shows_the_playhead_and_the_marks,
                                        setup, it_fixture_teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
