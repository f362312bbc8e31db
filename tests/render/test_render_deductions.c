/*
 * test_render_deductions.c: the replay view's D list of deductions, checked through the
 * windowed client's pictures. A real crane-server runs tests/integration/data/
 * debrief-lift.json twice as fast as real time with a recording; the headless crew of
 * test_debrief (the operator's quick-lift.script grazes the lamp post and runs through the
 * first STOP, the signal person gives debrief-signals.script) flies it to completion; the
 * server is stopped, which closes the recording and writes its debrief. The debrief's rows
 * (number, replay time, step) are the reference. A second crane-server hosts the recording
 * (--replay). A client core joining it as instructor gets the replay's deductions with
 * their words (MSG_REPLAY_DEDUCTIONS) before anything was replayed: the same steps, rules,
 * words and points as the debrief's table. Then a windowed instructor (pictures by F12 into
 * the test's folder):
 *   - presses D at the first step (the list opens): its panel at the top right has its
 *     header and one line per deduction of the debrief, the first in the selection's blue,
 *     and every row has its words (points, rule and what happened) from the start, though
 *     the replay has passed none of them;
 *   - presses Down and Enter (the replay steps onto the second deduction): the second line
 *     is selected and the timeline's playhead stands at the second deduction's step.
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
    it_procs ps;
    it_server live, replay;
    char dir[256], data[400], rec[800];
    unsigned long long step[MAX_DED]; /* the debrief's deductions, in its order */
    char rule[MAX_DED][80], what[MAX_DED][200];
    double points[MAX_DED];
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

/* The HTML text of a cell up to its "</td>", with the debrief's escapes undone, into out. */
static void cell_text(const char *p, char *out, size_t cap)
{
    static const struct {
        const char *esc, *c;
    } ents[] = {{"&amp;", "&"}, {"&lt;", "<"}, {"&gt;", ">"}, {"&quot;", "\""}, {"&#39;", "'"}};
    size_t k = 0;
    while (*p && strncmp(p, "</td>", 5) != 0 && k + 1 < cap) {
        size_t e = 0;
        for (; e < sizeof ents / sizeof ents[0]; e++)
            if (strncmp(p, ents[e].esc, strlen(ents[e].esc)) == 0)
                break;
        if (e < sizeof ents / sizeof ents[0]) {
            out[k++] = ents[e].c[0];
            p += strlen(ents[e].esc);
        } else {
            out[k++] = *p++;
        }
    }
    out[k] = '\0';
}

/* The debrief's deduction rows: <tr class="deduction"><td>N</td><td>TIME</td><td>STEP</td>
 * <td>RULE</td><td>WHAT</td><td>−POINTS</td></tr>. */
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
        const char *c = p + strlen(tag);
        for (int k = 0; k < 3 && c; k++) /* past the number, time and step cells */
            c = strstr(c + 1, "<td>");
        if (!c)
            break;
        cell_text(c + 4, f->rule[f->n_ded], sizeof f->rule[0]);
        c = strstr(c + 1, "<td>");
        if (!c)
            break;
        cell_text(c + 4, f->what[f->n_ded], sizeof f->what[0]);
        c = strstr(c + 1, "<td>");
        /* the points after the minus sign (U+2212, 3 bytes in UTF-8) */
        if (!c || sscanf(c + 4 + strlen("\xe2\x88\x92"), "%lf", &f->points[f->n_ded]) != 1)
            break;
        f->step[f->n_ded++] = step;
    }
    free(text);
    return f->n_ded;
}

/* The replay's first and last steps, and its deductions with their words as the server
 * sends them at the join, read as its instructor through the client core, before anything
 * was replayed: they must be the debrief's, row by row. The seat is free again for the
 * window afterwards. */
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
    const msg_replay_deductions *dl = NULL;
    double t0 = it_now();
    while (!rs && it_now() - t0 < 60.0) {
        cl_client_service(cl, 10);
        if (cl_client_state(cl) == CL_STATE_JOINED)
            rs = cl_client_replay_status(cl, NULL);
    }
    if (rs) {
        f->first = rs->first_step;
        f->last = rs->last_step;
        /* REPLAY_DEDUCTIONS comes before the first REPLAY_STATUS (docs/protocol.md 2) */
        dl = cl_client_replay_deductions(cl);
        assert_non_null(dl);
        assert_int_equal(rs->step, rs->first_step); /* nothing replayed yet */
        assert_int_equal(dl->n, f->n_ded);
        for (int i = 0; i < dl->n; i++) {
            fprintf(stderr, "  sent at the join: %d: step %llu -%g %s: %s\n", i + 1,
                    (unsigned long long)dl->d[i].step, (double)dl->d[i].points, dl->d[i].rule,
                    dl->d[i].text);
            assert_int_equal(dl->d[i].step, f->step[i]);
            assert_string_equal(dl->d[i].rule, f->rule[i]);
            assert_string_equal(dl->d[i].text, f->what[i]);
            /* the debrief prints 4 significant digits, the wire has a float */
            assert_near(dl->d[i].points, f->points[i], 5e-4 * f->points[i]);
        }
    }
    cl_client_disconnect(cl, 500);
    cl_client_destroy(cl);
    if (!rs || !it_file_wait_for(f->replay.err_path, "disconnected", 30.0))
        return -1;
    return f->last > f->first ? 0 : -1;
}

static int setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    if (!f || it_tmpdir(f->dir, sizeof f->dir, "render-deductions") != 0)
        return -1;
    mkdir(IMG_DIR, 0755);
    snprintf(f->data, sizeof f->data, "%s/data", f->dir);
    char err[512];
    snprintf(err, sizeof err, "%s/live.err", f->dir);
    const char *args[] = {
        "--scenario", DATA "/debrief-lift.json", "--data-dir", f->data, "--time-scale", "2", NULL};
    if (it_server_start(&f->ps, &f->live, args, err, 30.0) != 0)
        return -1;
    const char *op = it_server_code(&f->live, "operator", "TC1");
    const char *sig = it_server_code(&f->live, "signal", NULL);
    const char *sargs[] = {"--duration",   "40", "--script", DATA "/debrief-signals.script",
                           "--time-scale", "2",  NULL};
    const char *oargs[] = {"--duration",   "40", "--script", DATA "/quick-lift.script",
                           "--time-scale", "2",  NULL};
    pid_t oper = it_client_start(&f->ps, f->live.port, op, "operator", f->dir, oargs);
    pid_t ground = it_client_start(&f->ps, f->live.port, sig, "ground", f->dir, sargs);
    if (oper <= 0 || ground <= 0)
        return -1;
    /* the operator leaves when the lift is complete (or at its duration) */
    if (it_wait(&f->ps, oper, 90.0) != 0 || !it_file_wait_for(err, "event", 1)) {
        fprintf(stderr, "the live lift did not end well; see %s\n", f->dir);
        return -1;
    }
    it_wait(&f->ps, ground, 60.0);
    if (it_server_stop(&f->ps, &f->live, 60.0) != 0 || find_recording(f) != 0) {
        fprintf(stderr, "no recording in %s\n", f->data);
        return -1;
    }
    if (read_debrief(f) < 2) {
        fprintf(stderr, "the debrief of %s has fewer than two deductions\n", f->rec);
        return -1;
    }
    for (int i = 0; i < f->n_ded; i++)
        fprintf(stderr, "debrief: deduction %d at step %llu\n", i + 1, f->step[i]);
    snprintf(err, sizeof err, "%s/replay.err", f->dir);
    const char *rargs[] = {"--replay", f->rec, "--no-record", NULL};
    if (it_server_start(&f->ps, &f->replay, rargs, err, 30.0) != 0 || read_steps(f) != 0)
        return -1;
    fprintf(stderr, "replay: steps %llu..%llu\n", (unsigned long long)f->first,
            (unsigned long long)f->last);
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    fixture *f = *state;
    if (f) {
        it_procs_kill_all(&f->ps);
        free(f);
    }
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

static int is_bright(const uint8_t *c) /* a row's words, white or the selection's blue */
{
    return c[0] > 180 || c[1] > 180 || c[2] > 180;
}

/* Bright pixels of row i's words: right of the number, time and step columns (at most 27
 * characters, under 330 px at the list's size), on the row's own lines. */
static int words_px(const rk_image *s, int x0, int x1, int i)
{
    int base = (int)hud_deduction_list_y(s->w, s->h) + 20 * (i + 1), k = 0;
    for (int y = base - 11; y <= base + 2; y++)
        for (int x = x0 + 330; x <= x1; x++)
            k += is_bright(rk_px(s, x, y));
    return k;
}

/* The list: its header and one line per deduction, row `chosen` (from 0) in the selection's
 * blue, the opaque panel behind; with `seeked`, the replay's playhead at that deduction's
 * step. */
static void check_list(const fixture *f, const rk_image *s, int x0, int x1, int chosen, int seeked)
{
    int first[32];
    int top = (int)hud_deduction_list_y(s->w, s->h); /* the header's baseline */
    int bottom = top + 20 * f->n_ded + 6; /* the last row's baseline and its descenders */
    int n = rk_lines(s, x0, x1, top - 16, bottom, 6, is_text, first, 32);
    for (int i = 0; i < n; i++)
        fprintf(stderr, "  list line %d at y=%d\n", i, first[i]);
    assert_int_equal(n, 1 + f->n_ded); /* the header and one line per deduction */
    int sel[8];
    int n_sel = rk_lines(s, x0, x1, top - 16, bottom, 6, is_blue, sel, 8);
    assert_int_equal(n_sel, 1);
    assert_int_equal(sel[0], first[1 + chosen]);
    int panel = 0;
    for (int y = first[0]; y <= bottom; y++)
        panel += is_panel(rk_px(s, x0 - 4, y));
    assert_int_equal(panel, bottom - first[0] + 1);
    if (!seeked)
        return;
    float bx, by, bw, bh;
    hud_timeline_rect(s->w, s->h, &bx, &by, &bw, &bh);
    int best_x = -1, best = 0;
    for (int x = (int)bx; x < (int)(bx + bw); x++) {
        int k = 0;
        for (int y = (int)by + 2; y < (int)(by + bh) - 2; y++)
            k += is_white(rk_px(s, x, y));
        if (k > best) {
            best = k;
            best_x = x;
        }
    }
    double want_x = bx + (double)(f->step[chosen] - f->first) / (double)(f->last - f->first) * bw;
    fprintf(stderr, "playhead at x=%d, deduction %d at x=%.1f\n", best_x, chosen + 1, want_x);
    assert_in_range(best_x, (int)(want_x - 3), (int)(want_x + 3));
}

static void test_the_d_list_has_every_deductions_words_from_the_start(void **state)
{
    fixture *f = *state;
    if (!rk_have_xdotool()) {
        fprintf(stderr, "SKIP: xdotool is not installed (scripts/deps.sh)\n");
        skip();
    }
    const char *code = it_server_code(&f->replay, "instructor", NULL);
    assert_non_null(code);
    char bin[512], conn[64], size[32], err[600];
    it_bin(bin, sizeof bin, "crane-client");
    snprintf(conn, sizeof conn, "127.0.0.1:%u", (unsigned)f->replay.port);
    snprintf(size, sizeof size, "%dx%d", W, H);
    snprintf(err, sizeof err, "%s/inst.err", f->dir);
    const char *argv[] = {bin,      "--connect", conn,       "--code",   code,
                          "--name", "inst",      "--size",   size,       "--msaa",
                          "0",      "--mute",    "--camera", "overview", NULL};
    pid_t p = rk_spawn_in(&f->ps, f->dir, argv, err);
    assert_int_gt(p, 0);
    it_assert_file_wait_for(err, "joined session", 60);
    it_sleep(2.0); /* the first snapshots and the replay's marks */
    /* the list: 16 px from the right edge, clear of the LMI panel (12 .. 342 px) by 24 px */
    int x0 = W - 16 - (W - 382), x1 = W - 16;

    /* At the first step nothing was replayed: the list has every row's words already. */
    rk_press(p, "d");
    it_sleep(1.0);
    rk_image s = {0};
    rk_shoot(p, f->dir, err, 1, &s);
    assert_int_equal(f->step[0] > f->first, 1); /* the playhead is at none of them */
    check_list(f, &s, x0, x1, 0, 0);
    for (int i = 0; i < f->n_ded; i++) {
        int k = words_px(&s, x0, x1, i);
        fprintf(stderr, "  at the start: row %d (step %llu): %d px of words\n", i + 1, f->step[i],
                k);
        assert_int_gt(k, 30);
    }
    free(s.rgb);

    /* Down and Enter: the replay steps onto the second deduction. */
    rk_press(p, "Down Return");
    it_sleep(1.0);
    rk_shoot(p, f->dir, err, 2, &s);
    check_list(f, &s, x0, x1, 1, 1);
    free(s.rgb);
    char keep[1200];
    snprintf(keep, sizeof keep,
             "cp '%s/crane-shot-1.png' '%s/replay-deductions.png' && "
             "cp '%s/crane-shot-2.png' '%s/replay-deductions-seek.png'",
             f->dir, IMG_DIR, f->dir, IMG_DIR);
    if (system(keep) != 0)
        fprintf(stderr, "could not keep copies of the pictures in %s\n", f->dir);
    rk_press(p, "Escape Escape");
    assert_int_equal(it_wait(&f->ps, p, 60.0), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_d_list_has_every_deductions_words_from_the_start),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
