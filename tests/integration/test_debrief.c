/*
 * test_debrief.c: the assessment and the debrief of a scripted session, end to end. The
 * real crane-server runs debrief-lift.json (the quick lift with a lamp post beside the
 * truck); a headless operator flies quick-lift.script, whose slew makes the bundle graze the
 * lamp post and runs on through the signal person's first STOP; a headless signal person
 * gives debrief-signals.script; an instructor watches and ends the session.
 *
 * The deductions the session must have are derived from what the recording says happened,
 * by the rules in debrief-lift.json's "assessment" object: the collision's impact speed
 * picks its band, the ignored STOP costs its points 2 s (its limit) after the STOP's tick,
 * and the time beyond the 12 s reference until the completion's tick costs a point a second.
 * Those three, and nothing else, must be what the instructor was sent live (PEV_DEDUCTION,
 * then PEV_SCORE), what the catalog stores, and what the debrief the server wrote beside
 * the recording lists, with the replay time and step of each. crane-server --debrief writes
 * the same file again. Then headless Chromium renders the debrief: its DOM after layout
 * holds the score and the deductions, and its screenshot is not blank and shows the plots'
 * lines and the deduction markers. Where Chromium is not installed that part is skipped
 * with a message (scripts/deps.sh installs it).
 *
 * The course of issue 15 is the same crew, twice as fast as real time, with an
 * instructor's script (a gust, an LMI drift, a signal-channel loss) and the admin ending
 * the session; its deductions (now with the drifted LMI's warnings) are checked the same
 * way, down to the browser. A server killed with kill -9 leaves a recording whose debrief
 * (of the intact part, marked incomplete) is written when its catalog row is finished:
 * by the next listing or the next server to start on the data directory.
 */
#include "client.h"
#include "harness.h"
#include "record.h"
#ifdef CRANE_HAVE_PNG
#include "gfx_local.h"
#endif

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "asserts.h"

#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define SCENARIO CRANE_SOURCE_DIR "/tests/integration/data/debrief-lift.json"
#define SCRIPT CRANE_SOURCE_DIR "/tests/integration/data/quick-lift.script"
#define SIGNALS CRANE_SOURCE_DIR "/tests/integration/data/debrief-signals.script"
#define MAX_DED 16
/* The course's --time-scale. The crew's scripts run on their clients' clocks, so a server
 * that falls behind (a loaded machine, ASan's 2-3x slower code) flies another lift: at 8 on
 * a busy machine and at 3 under ASan the bundle swung back into the lamp post and the lift
 * was not completed. */
#if defined(__SANITIZE_ADDRESS__)
#define COURSE_SCALE "1"
#else
#define COURSE_SCALE "2"
#endif

/* debrief-lift.json's rules, as docs/scenario-format.md defines them. */
#define STOP_LIMIT_S 2.0
#define STOP_POINTS 10.0
#define REFERENCE_S 12.0
#define TIME_POINTS_PER_S 1.0
#define TIME_MAX_POINTS 10.0
#define LMI_WARNING_POINTS 3.0
#define LMI_CUTOUT_POINTS 10.0
#define PASS_POINTS 70.0
static double band_points(double speed)
{
    return speed <= 0.2 ? 5 : speed <= 2.0 ? 10 : 25;
}

typedef struct {
    uint64_t tick;
    char kind[2 * SIM_ID_LEN + 2];
    double points;
} want_ded;

typedef struct {
    it_fixture it; /* the server and the folder */
    char data[300];
    char run_err[300];
} fixture;

static int setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    if (!f)
        return -1;
    f->it.srv.out_fd = -1; /* no server yet: nothing for it_fixture_stop() to close */
    *state = f;
    return 0;
}

/* Starts crane-server on debrief-lift.json with its data directory in the test's folder,
 * and the server arguments `extra` (NULL-terminated; may be NULL). */
static void start(fixture *f, const char *const *extra)
{
    char tmp[256];
    if (it_tmpdir(tmp, sizeof tmp, "debrief-data") != 0)
        fail_msg("no temporary folder");
    snprintf(f->data, sizeof f->data, "%s/data", tmp);
    const char *args[16] = {"--scenario", SCENARIO, "--data-dir", f->data};
    int n = 4;
    for (int i = 0; extra && extra[i] && n < 15; i++)
        args[n++] = extra[i];
    args[n] = NULL;
    assert_int_equal(it_fixture_start(&f->it, "debrief", args), 0);
    snprintf(f->run_err, sizeof f->run_err, "%s/run.err", f->it.dir);
}

/* The headless crew: the operator flies quick-lift.script, "ground" signals; with scale
 * (may be NULL) as their --time-scale. */
static void start_crew(fixture *f, const char *scale)
{
    const char *sig = it_server_code(&f->it.srv, "signal", NULL);
    const char *op = it_server_code(&f->it.srv, "operator", "TC1");
    const char *const signal_args[] = {
        "--duration", "40", "--script", SIGNALS, scale ? "--time-scale" : NULL, scale, NULL};
    const char *const script_args[] = {
        "--duration", "40", "--script", SCRIPT, scale ? "--time-scale" : NULL, scale, NULL};
    uint16_t port = f->it.srv.port;
    pid_t oper = it_client_start(&f->it.ps, port, op, "operator", f->it.dir, script_args);
    assert_int_gt(oper, 0);
    pid_t ground = it_client_start(&f->it.ps, port, sig, "ground", f->it.dir, signal_args);
    assert_int_gt(ground, 0);
}

static int run(fixture *f, const char *const *argv, const char *out_path, double timeout_s)
{
    return it_run(&f->it.ps, argv, out_path, f->run_err, timeout_s);
}

/* The one recording in DATA/recordings. */
static void find_recording(const fixture *f, char *out, size_t cap)
{
    char dir[400];
    snprintf(dir, sizeof dir, "%s/recordings", f->data);
    DIR *d = opendir(dir);
    assert_non_null(d);
    int found = 0;
    struct dirent *de;
    while ((de = readdir(d)) != NULL) {
        size_t n = strlen(de->d_name);
        if (n > 5 && strcmp(de->d_name + n - 5, ".crec") == 0) {
            snprintf(out, cap, "%s/%s", dir, de->d_name);
            found++;
        }
    }
    closedir(d);
    assert_int_equal(found, 1);
}

/* The deductions the rules give for what the recording says happened. */
static int expected_deductions(const char *file, want_ded *w, double *dt_out)
{
    rec_reader *r = NULL;
    char err[512];
    if (rec_reader_open(&r, file, NULL, err, sizeof err) != 0)
        fail_msg("%s", err);
    double dt = rec_reader_header(r)->dt;
    int n_ev = 0, n = 0, stops = 0;
    const rec_event *ev = rec_reader_events(r, &n_ev);
    uint64_t complete = 0, parted = 0;
    int ended = 0;
    for (int i = 0; i < n_ev && n < MAX_DED - 1; i++) {
        const rec_event *e = &ev[i];
        if (e->type == PEV_SIM_BASE + EV_COLLISION_END) {
            parted = e->tick;
            ended = 1;
        }
        /* a touch within 1 s of the separation is a rebound of the same contact */
        if (e->type == PEV_SIM_BASE + EV_COLLISION &&
            !(ended && (double)(e->tick - parted) * dt < 1.0)) {
            assert_string_equal(e->a, "lamp_post");
            w[n++] =
                (want_ded){.tick = e->tick, .kind = "collision", .points = band_points(e->value)};
        }
        if (e->type == PEV_SIGNAL && strcmp(e->b, "STOP") == 0 && stops++ == 0)
            /* the first STOP is the one the operator's script runs through */
            w[n++] = (want_ded){.tick = e->tick + (uint64_t)llround(STOP_LIMIT_S / dt),
                                .kind = "stop_response",
                                .points = STOP_POINTS};
        /* each warning and each cut-out (the world raises them once until they clear) */
        if (e->type == PEV_SIM_BASE + EV_OVERLOAD_WARNING)
            w[n++] =
                (want_ded){.tick = e->tick, .kind = "lmi_warning", .points = LMI_WARNING_POINTS};
        if (e->type == PEV_SIM_BASE + EV_OVERLOAD_CUTOUT)
            w[n++] = (want_ded){.tick = e->tick, .kind = "lmi_cutout", .points = LMI_CUTOUT_POINTS};
        if (e->type == PEV_SIM_BASE + EV_COMPLETE && !complete)
            complete = e->tick;
    }
    assert_int_equal(stops, 1);
    assert_int_gt(complete, 0);
    double took = (double)complete * dt; /* the session's examiner started at tick 0 */
    if (took > REFERENCE_S)
        w[n++] =
            (want_ded){.tick = complete,
                       .kind = "time",
                       .points = fmin(TIME_MAX_POINTS, (took - REFERENCE_S) * TIME_POINTS_PER_S)};
    /* in step order, as the examiner lists them */
    for (int i = 1; i < n; i++)
        for (int j = i; j > 0 && w[j].tick < w[j - 1].tick; j--) {
            want_ded t = w[j];
            w[j] = w[j - 1];
            w[j - 1] = t;
        }
    rec_reader_close(r);
    *dt_out = dt;
    return n;
}

/* The recorded PEV_DEDUCTION events and the PEV_SCORE. */
static int recorded_deductions(const char *file, want_ded *out, double *score)
{
    rec_reader *r = NULL;
    char err[512];
    if (rec_reader_open(&r, file, NULL, err, sizeof err) != 0)
        fail_msg("%s", err);
    int n_ev = 0, n = 0, scores = 0;
    const rec_event *ev = rec_reader_events(r, &n_ev);
    for (int i = 0; i < n_ev; i++) {
        if (ev[i].type == PEV_DEDUCTION && n < MAX_DED) {
            out[n].tick = ev[i].tick;
            snprintf(out[n].kind, sizeof out[n].kind, "%s", ev[i].a);
            out[n].points = ev[i].value;
            n++;
        }
        if (ev[i].type == PEV_SCORE) {
            *score = ev[i].value;
            scores++;
        }
    }
    assert_int_equal(scores, 1);
    rec_reader_close(r);
    return n;
}

static void assert_same_deductions(const want_ded *got, int n_got, const want_ded *want, int n)
{
    if (n_got != n) {
        for (int i = 0; i < n_got; i++)
            fprintf(stderr, "got  %s at %llu: %g\n", got[i].kind, (unsigned long long)got[i].tick,
                    got[i].points);
        for (int i = 0; i < n; i++)
            fprintf(stderr, "want %s at %llu: %g\n", want[i].kind, (unsigned long long)want[i].tick,
                    want[i].points);
    }
    assert_int_equal(n_got, n);
    for (int i = 0; i < n; i++) {
        assert_string_equal(got[i].kind, want[i].kind);
        assert_int_equal(got[i].tick, want[i].tick);
        /* the wire's value is a float32 */
        if (!(fabs(got[i].points - want[i].points) <= 1e-4))
            fail_msg("%s at %llu: %.6g points, want %.6g", want[i].kind,
                     (unsigned long long)want[i].tick, got[i].points, want[i].points);
    }
}

/* Counts the non-overlapping occurrences of needle in text. */
static int count_of(const char *text, const char *needle)
{
    int n = 0;
    for (const char *p = text; (p = strstr(p, needle)) != NULL; p += strlen(needle))
        n++;
    return n;
}

/* The debrief (its HTML, or the DOM Chromium serialised after layout) lists each deduction
 * as a row: number, replay time, step, rule; and the score. */
static void assert_debrief_text(const char *html, const want_ded *w, int n, double dt, double score)
{
    assert_int_equal(count_of(html, "<tr class=\"deduction\">"), n);
    for (int i = 0; i < n; i++) {
        double t = (double)w[i].tick * dt;
        long long ds = llround(t * 10);
        char row[160];
        snprintf(row, sizeof row,
                 "<tr class=\"deduction\"><td>%d</td><td>%02lld:%02lld.%lld</td><td>%llu</td>"
                 "<td>%s</td>",
                 i + 1, ds / 10 / 60, ds / 10 % 60, ds % 10, (unsigned long long)w[i].tick,
                 w[i].kind);
        if (!strstr(html, row))
            fail_msg("the debrief lacks the row %s", row);
        char pts[64];
        snprintf(pts, sizeof pts, "−%.4g</td></tr>", w[i].points);
        assert_contains(html, pts);
    }
    char sc[64];
    snprintf(sc, sizeof sc, "%.1f / 100</span>", score);
    if (!strstr(html, sc))
        fail_msg("the debrief lacks the score %s", sc);
    /* the three plots, the plan view and the signal timeline are drawn */
    assert_contains(html, "id=\"plot-sway\"");
    assert_contains(html, "id=\"plot-capacity\"");
    assert_contains(html, "id=\"plot-height\"");
    assert_contains(html, "id=\"plan\"");
    assert_contains(html, "id=\"signals\"");
    assert_contains(html, ">operator/TC1</td><td>operator</td>");
    assert_contains(html, ">signal</td><td>ground</td>");
    assert_contains(html, ">instructor</td><td>instructor</td>");
    /* self-contained: nothing is fetched */
    assert_not_contains(html, "http://");
    assert_not_contains(html, "https://");
    assert_not_contains(html, "<script");
}

/* A browser binary on PATH, or NULL. */
static const char *find_chromium(char *buf, size_t cap)
{
    static const char *const names[] = {"chromium", "chromium-browser", "google-chrome"};
    const char *path = getenv("PATH");
    if (!path)
        return NULL;
    for (size_t k = 0; k < sizeof names / sizeof names[0]; k++) {
        const char *p = path;
        while (*p) {
            size_t n = strcspn(p, ":");
            snprintf(buf, cap, "%.*s/%s", (int)n, p, names[k]);
            if (access(buf, X_OK) == 0)
                return buf;
            p += n + (p[n] == ':');
        }
    }
    return NULL;
}

static void in_the_browser(fixture *f, const char *html_path, const want_ded *w, int n, double dt,
                           double score)
{
    char bin[512];
    if (!find_chromium(bin, sizeof bin)) {
        fprintf(stderr, "test_debrief: SKIPPED the browser check: no chromium on PATH "
                        "(scripts/deps.sh installs Debian's chromium)\n");
        skip();
    }
    char url[800], dom[400], shot[400], prof[400], arg_shot[500], arg_prof[500];
    snprintf(url, sizeof url, "file://%s", html_path);
    snprintf(dom, sizeof dom, "%s/dom.html", f->it.dir);
    snprintf(shot, sizeof shot, "%s/debrief.png", f->it.dir);
    snprintf(prof, sizeof prof, "%s/chromium-profile", f->it.dir);
    snprintf(arg_shot, sizeof arg_shot, "--screenshot=%s", shot);
    snprintf(arg_prof, sizeof arg_prof, "--user-data-dir=%s", prof);
    const char *dump[] = {bin,
                          "--headless",
                          "--no-sandbox",
                          "--disable-gpu",
                          "--no-first-run",
                          arg_prof,
                          "--dump-dom",
                          url,
                          NULL};
    assert_int_equal(run(f, dump, dom, 180), 0);
    char *text = it_read_file(dom, NULL);
    assert_non_null(text);
    /* the DOM after parsing and layout: the same rows, the same score */
    assert_debrief_text(text, w, n, dt, score);
    /* each plot's line has its points (the parser kept the SVG) */
    assert_in_range(count_of(text, "<polyline class=\"line\""), 3, 12);
    free(text);

    const char *grab[] = {bin,
                          "--headless",
                          "--no-sandbox",
                          "--disable-gpu",
                          "--no-first-run",
                          "--hide-scrollbars",
                          "--window-size=1000,2600",
                          arg_prof,
                          arg_shot,
                          url,
                          NULL};
    assert_int_equal(run(f, grab, NULL, 180), 0);
#ifdef CRANE_HAVE_PNG
    uint8_t *rgb = NULL;
    int wd = 0, ht = 0;
    assert_int_equal(gfx_png_read(shot, &rgb, &wd, &ht), 0);
    assert_int_equal(wd, 1000);
    assert_int_equal(ht, 2600);
    long inked = 0, red = 0, blue = 0;
    for (long i = 0; i < (long)wd * ht; i++) {
        int r = rgb[3 * i], g = rgb[3 * i + 1], b = rgb[3 * i + 2];
        inked += r < 235 || g < 235 || b < 235;
        /* the deduction lines and markers (#d01010) */
        red += r > 170 && g < 90 && b < 90;
        /* the crane's line in the plots and the plan (#1f5fbf) */
        blue += r < 90 && g > 60 && g < 140 && b > 150;
    }
    free(rgb);
    /* not blank: a page of text, tables and plots inks some 5 % of its pixels */
    if (!(inked > (long)wd * ht / 40))
        fail_msg("the screenshot is nearly blank: %ld of %ld pixels inked", inked, (long)wd * ht);
    /* three deduction lines over three plots of 130 px and their markers */
    if (!(red > 300))
        fail_msg("%ld red pixels: the deduction marks are not drawn", red);
    /* the plotted lines: three plots 840 px wide and the hook's path */
    if (!(blue > 1500))
        fail_msg("%ld blue pixels: the plots' lines are not drawn", blue);
#else
    struct stat sb;
    assert_int_equal(stat(shot, &sb), 0);
    fprintf(stderr, "test_debrief: the screenshot's pixels are not checked: no PNG reader "
                    "(client_gfx is not built)\n");
#endif
}

/* What the instructor was sent: the deductions, the completion's time, the score. */
typedef struct {
    want_ded ded[MAX_DED];
    int n;
    double complete_t, score;
} seen_events;

static void drain(cl_client *ins, seen_events *s, double dt)
{
    cl_client_service(ins, 5);
    msg_event e;
    while (cl_client_next_event(ins, &e)) {
        if (e.type == PEV_DEDUCTION && s->n < MAX_DED) {
            s->ded[s->n].tick = e.tick;
            snprintf(s->ded[s->n].kind, sizeof s->ded[s->n].kind, "%s", e.a);
            s->ded[s->n].points = e.value;
            s->n++;
        }
        if (e.type == PEV_SIM_BASE + EV_COMPLETE)
            s->complete_t = e.tick * dt;
        if (e.type == PEV_SCORE)
            s->score = e.value;
    }
}

/* A scored session's recording and what was made of it. */
typedef struct {
    char file[600], html[700];
    want_ded want[MAX_DED];
    int n;
    double dt, score;
} scored;

/* The ended session's recording (the one in DATA), scored by the rules from its events:
 * its recorded deductions and score, the catalog's row and the debrief the server wrote
 * must all agree with that, and crane-server --debrief writes the same debrief again. */
static void check_scored_recording(fixture *f, scored *s)
{
    find_recording(f, s->file, sizeof s->file);
    snprintf(s->html, sizeof s->html, "%.*s.html", (int)(strlen(s->file) - 5), s->file);
    s->n = expected_deductions(s->file, s->want, &s->dt);
    s->score = 100;
    for (int i = 0; i < s->n; i++)
        s->score -= s->want[i].points;

    want_ded rec[MAX_DED];
    double rec_score = NAN;
    int n_rec = recorded_deductions(s->file, rec, &rec_score);
    assert_same_deductions(rec, n_rec, s->want, s->n);
    if (!(fabs(rec_score - s->score) <= 1e-4))
        fail_msg("recorded score %.6g, want %.6g", rec_score, s->score);

    /* the catalog keeps the score and the count */
    char bin[512], list[400];
    it_bin(bin, sizeof bin, "crane-server");
    snprintf(list, sizeof list, "%s/list.json", f->it.dir);
    const char *ls[] = {bin, "--list-recordings", "--data-dir", f->data, "--json", NULL};
    assert_int_equal(run(f, ls, list, 30), 0);
    char *listing = it_read_file(list, NULL);
    assert_non_null(listing);
    char want_json[96];
    snprintf(want_json, sizeof want_json, "\"score\": %.9g, \"passed\": %s, \"deductions\": %d",
             s->score, s->score >= PASS_POINTS ? "true" : "false", s->n);
    if (!strstr(listing, want_json))
        fail_msg("the catalog lacks %s:\n%s", want_json, listing);
    free(listing);

    /* the debrief the server wrote */
    if (!it_file_wait_for(s->html, "</html>", 120))
        fail_msg("no debrief at %s (see %s/server.err)", s->html, f->it.dir);
    size_t len = 0;
    char *text = it_read_file(s->html, &len);
    assert_non_null(text);
    assert_debrief_text(text, s->want, s->n, s->dt, s->score);
    assert_not_contains(text, "id=\"incomplete\""); /* the session ended as sessions do */

    /* --debrief writes the same file again */
    assert_int_equal(unlink(s->html), 0);
    char out[400];
    snprintf(out, sizeof out, "%s/debrief.out", f->it.dir);
    const char *db[] = {bin, "--debrief", s->file, NULL};
    assert_int_equal(run(f, db, out, 120), 0);
    size_t len2 = 0;
    char *again = it_read_file(s->html, &len2);
    assert_non_null(again);
    assert_int_equal(len2, len);
    assert_memory_equal(again, text, len);
    free(again);
    free(text);
}

static void a_scripted_session_is_scored_and_its_debrief_renders_in_a_browser(void **state)
{
    fixture *f = *state;
    start(f, NULL);
    cl_client *ins =
        it_join(f->it.srv.port, it_server_code(&f->it.srv, "instructor", NULL), "instructor", 30);
    assert_non_null(ins);
    start_crew(f, NULL);

    /* until the lift is complete (the bots leave then) and a second more */
    double dt = 1.0 / 120;
    seen_events live = {.complete_t = INFINITY, .score = NAN};
    double deadline = it_now() + 90;
    for (;;) {
        drain(ins, &live, dt);
        const proto_state *st = cl_client_latest(ins);
        if (st && st->tick * dt >= live.complete_t + 1.0)
            break;
        if (it_now() > deadline)
            fail_msg("the lift was not completed");
    }
    msg_instructor end = {
        .cmd = ICMD_END, .session_id = cl_client_welcome(ins)->session_id, .crane = -1};
    assert_int_equal(cl_client_send_instructor(ins, &end), 0);
    deadline = it_now() + 10;
    while (it_now() < deadline && isnan(live.score))
        drain(ins, &live, dt);
    cl_client_destroy(ins);
    assert_false(isnan(live.score));

    /* The recording closed when the session ended; its debrief is written beside it. */
    static scored s;
    check_scored_recording(f, &s);
    assert_int_equal(s.n, 3); /* the lamp post (one contact), the ignored STOP, the time */
    /* live, to the instructor, as recorded */
    assert_same_deductions(live.ded, live.n, s.want, s.n);
    if (!(fabs(live.score - s.score) <= 1e-4))
        fail_msg("live score %.6g, want %.6g", live.score, s.score);
    in_the_browser(f, s.html, s.want, s.n, s.dt, s.score);
}

/* How many of the deductions are of this kind. */
static int kind_count(const want_ded *w, int n, const char *kind)
{
    int k = 0;
    for (int i = 0; i < n; i++)
        k += strcmp(w[i].kind, kind) == 0;
    return k;
}

/* The course of issue 15 as a trainer runs it, twice as fast as real time: the
 * crew of the test above, an instructor whose script sets a gust, makes the LMI read double
 * (a 100 % drift: the 44-47 % of capacity the bundle takes then reads 88-94 %, over the
 * 90 % warning and under the 100 % cut-out) and drops the signal channel after the STOP
 * (at 6.5 s; the STOP comes at 5 s), and the admin who ends the
 * session once the lift is complete. The deductions are derived from the recorded events:
 * the lamp post, the STOP the operator ran through, the time, and one LMI warning for each
 * the drifted LMI raised; nothing else. The operator got the signals given before the
 * channel dropped and none after. */
static void a_scripted_course_has_exactly_its_deductions_and_its_debrief_holds_them(void **state)
{
    fixture *f = *state;
    const char *const extra[] = {"--time-scale", COURSE_SCALE, "--codes", "admin=ADMIN42", NULL};
    start(f, extra);
    char spath[400];
    snprintf(spath, sizeof spath, "%s/instructor.script", f->it.dir);
    assert_int_equal(it_write_file(spath, "# the conditions of the day, then two faults\n"
                                          "0.5  gust 3 0.5 2\n"
                                          "0.5  fault TC1 lmi_drift 100\n"
                                          "6.5  fault all signal_drop\n"
                                          "7    end\n"),
                     0);
    const char *const ins_args[] = {"--time-scale", COURSE_SCALE, "--script", spath, NULL};
    pid_t ins =
        it_client_start(&f->it.ps, f->it.srv.port, it_server_code(&f->it.srv, "instructor", NULL),
                        "instructor", f->it.dir, ins_args);
    assert_int_gt(ins, 0);
    start_crew(f, COURSE_SCALE);
    assert_int_equal(it_wait(&f->it.ps, ins, 60), 0);

    /* The lift completes (the ground's events say so); then the admin ends the session. */
    char ground[400], oper[400];
    it_client_file(ground, sizeof ground, f->it.dir, "ground", "jsonl");
    it_client_file(oper, sizeof oper, f->it.dir, "operator", "jsonl");
    if (!it_file_wait_for(ground, "\"type\":\"complete\"", 90))
        fail_msg("the lift was not completed (%s)", ground);
    it_sleep(0.25);
    snprintf(spath, sizeof spath, "%s/admin.script", f->it.dir);
    assert_int_equal(it_write_file(spath, "0 end_session 1\n0.5 end\n"), 0);
    const char *const admin_args[] = {"--time-scale", COURSE_SCALE, "--script", spath, NULL};
    pid_t admin =
        it_client_start(&f->it.ps, f->it.srv.port, "ADMIN42", "admin", f->it.dir, admin_args);
    assert_int_gt(admin, 0);
    assert_int_equal(it_wait(&f->it.ps, admin, 30), 0);
    if (!it_file_wait_for(f->it.srv.err_path, "session 1: score", 10))
        fail_msg("the session was not scored (%s)", f->it.srv.err_path);

    static scored s;
    check_scored_recording(f, &s);
    for (int i = 0; i < s.n; i++)
        printf("deduction %d: %s at step %llu (%.3f s), %g points\n", i + 1, s.want[i].kind,
               (unsigned long long)s.want[i].tick, (double)s.want[i].tick * s.dt, s.want[i].points);
    int touches = kind_count(s.want, s.n, "collision"); /* the lamp post, each a deduction */
    assert_in_range(touches, 1, 3);
    assert_int_equal(kind_count(s.want, s.n, "stop_response"), 1);
    assert_int_equal(kind_count(s.want, s.n, "time"), 1);
    int warnings = kind_count(s.want, s.n, "lmi_warning");
    assert_in_range(warnings, 1, MAX_DED);
    assert_int_equal(s.n, touches + 2 + warnings + kind_count(s.want, s.n, "lmi_cutout"));

    /* The recording has the instructor's gust and faults; the operator got exactly the
     * signals given before the channel dropped. */
    rec_reader *r = NULL;
    char err[512];
    if (rec_reader_open(&r, s.file, NULL, err, sizeof err) != 0)
        fail_msg("%s", err);
    int n_ev = 0, gusts = 0, drifts = 0;
    const rec_event *ev = rec_reader_events(r, &n_ev);
    uint64_t drop = 0;
    for (int i = 0; i < n_ev; i++) {
        gusts += ev[i].type == PEV_GUST && strcmp(ev[i].a, "instructor") == 0;
        drifts += ev[i].type == PEV_FAULT && strcmp(ev[i].b, "lmi_drift") == 0;
        if (ev[i].type == PEV_FAULT && strcmp(ev[i].b, "signal_drop") == 0 && !drop)
            drop = ev[i].tick;
    }
    assert_int_equal(gusts, 1);
    assert_int_equal(drifts, 1);
    assert_int_gt(drop, 0);
    static it_event got[512];
    int n_got = it_read_events(oper, got, 512), k = 0, before = 0, after = 0;
    assert_in_range(n_got, 1, 512);
    for (int i = 0; i < n_ev; i++) {
        if (ev[i].type != PEV_SIGNAL)
            continue;
        if (ev[i].tick >= drop) {
            after++;
            continue;
        }
        before++;
        while (k < n_got && strcmp(got[k].type, "signal") != 0)
            k++;
        if (k == n_got)
            fail_msg("the operator did not get the %s at step %llu", ev[i].b,
                     (unsigned long long)ev[i].tick);
        assert_string_equal(got[k].b, ev[i].b);
        assert_int_equal(got[k].tick, ev[i].tick);
        k++;
    }
    while (k < n_got && strcmp(got[k].type, "signal") != 0)
        k++;
    if (k < n_got)
        fail_msg("the operator got a %s at step %u, after the channel dropped at %llu", got[k].b,
                 got[k].tick, (unsigned long long)drop);
    printf("signals: %d before the drop at step %llu (the operator got them), %d after\n", before,
           (unsigned long long)drop, after);
    assert_in_range(after, 1, 16); /* the LOWER at least */
    rec_reader_close(r);

    in_the_browser(f, s.html, s.want, s.n, s.dt, s.score);
}

/* Runs the lamp-post lift at COURSE_SCALE and kill -9s the server
 * past the collision and the ignored STOP's limit, and a flush. */
static void crash_a_session(fixture *f)
{
    const char *const extra[] = {"--time-scale", COURSE_SCALE, NULL};
    start(f, extra);
    start_crew(f, COURSE_SCALE);
    char ev[400];
    it_client_file(ev, sizeof ev, f->it.dir, "ground", "jsonl");
    if (!it_file_wait_for(ev, "\"type\":\"deduction\",\"a\":\"stop_response\"", 90))
        fail_msg("no stop_response deduction reached the signal person (%s)", ev);
    it_sleep(1.5); /* the recording flushes once a second of session time */
    it_kill(f->it.srv.pid);
    assert_int_equal(it_wait(&f->it.ps, f->it.srv.pid, 10), 128 + 9);
    close(f->it.srv.out_fd);
    f->it.srv.out_fd = -1;
}

/* The debrief a crashed session's recording got when its catalog row was made incomplete:
 * marked incomplete, up to the last step the recording's intact part reaches, with the
 * lamp post and the STOP among its deductions. */
static void assert_incomplete_debrief(const char *file, const char *html)
{
    if (!it_file_wait_for(html, "</html>", 120))
        fail_msg("no debrief at %s for the crashed session", html);
    rec_reader *r = NULL;
    char err[512];
    if (rec_reader_open(&r, file, NULL, err, sizeof err) != 0)
        fail_msg("%s", err);
    const rec_info *in = rec_reader_info(r);
    assert_int_equal(in->closed, 0);
    char step[64];
    snprintf(step, sizeof step, "(step %llu); the score", (unsigned long long)in->last_step);
    rec_reader_close(r);
    char *page = it_read_file(html, NULL);
    assert_non_null(page);
    if (!strstr(page, "<p class=\"warning\" id=\"incomplete\">INCOMPLETE: ") ||
        !strstr(page, step) || !strstr(page, "(incomplete)</h1>"))
        fail_msg("the debrief of the crashed session is not marked incomplete to %s:\n%.2000s",
                 step, page);
    assert_contains(page, "<td>collision</td>");
    assert_contains(page, "<td>stop_response</td>");
    free(page);
}

/* A server killed mid-session leaves its recording without a score (the catalog's row is
 * made incomplete, "score": null, when the catalog is next listed) and the listing has its
 * debrief written, marked incomplete; crane-server --debrief scores it, writes its debrief
 * and gives the row the debrief's score and deductions. */
static void debrief_of_a_crashed_session_scores_its_catalog_row(void **state)
{
    fixture *f = *state;
    crash_a_session(f);

    char bin[512], list[400], out[400], file[600], html[700];
    it_bin(bin, sizeof bin, "crane-server");
    snprintf(list, sizeof list, "%s/list.json", f->it.dir);
    const char *ls[] = {bin, "--list-recordings", "--data-dir", f->data, "--json", NULL};
    assert_int_equal(run(f, ls, list, 30), 0);
    char *text = it_read_file(list, NULL);
    assert_non_null(text);
    if (!strstr(text, "\"result\": \"incomplete\"") || !strstr(text, "\"score\": null"))
        fail_msg("the crashed session's row:\n%s", text);
    free(text);

    find_recording(f, file, sizeof file);
    snprintf(html, sizeof html, "%.*s.html", (int)(strlen(file) - 5), file);
    assert_incomplete_debrief(file, html);

    snprintf(out, sizeof out, "%s/debrief.out", f->it.dir);
    const char *db[] = {bin, "--debrief", file, "--data-dir", f->data, NULL};
    assert_int_equal(run(f, db, out, 120), 0);
    text = it_read_file(out, NULL);
    assert_non_null(text);
    double score = NAN;
    const char *at = strstr(text, "catalog 1 score ");
    if (!at || sscanf(at, "catalog 1 score %lf", &score) != 1)
        fail_msg("--debrief did not score the catalog's row:\n%s", text);
    free(text);
    char *page = it_read_file(html, NULL);
    assert_non_null(page);
    char want[64];
    snprintf(want, sizeof want, "%.1f / 100</span>", score);
    assert_contains(page, want);
    int rows = count_of(page, "<tr class=\"deduction\">");
    free(page);
    assert_in_range(rows, 2, MAX_DED); /* the lamp post and the STOP at least */

    assert_int_equal(run(f, ls, list, 30), 0);
    text = it_read_file(list, NULL);
    assert_non_null(text);
    char row[96];
    snprintf(row, sizeof row, "\"deductions\": %d}", rows);
    if (strstr(text, "\"score\": null") || !strstr(text, row))
        fail_msg("the row after --debrief (want %d deductions, score %.1f):\n%s", rows, score,
                 text);
    free(text);
}

/* The next server to start on the data directory finishes the crashed session's row and
 * writes its debrief (here one with only the scenario library, which records nothing of
 * its own). */
static void a_server_starting_after_a_crash_writes_the_crashed_sessions_debrief(void **state)
{
    fixture *f = *state;
    crash_a_session(f);
    char file[600], html[700], err[400];
    find_recording(f, file, sizeof file);
    snprintf(html, sizeof html, "%.*s.html", (int)(strlen(file) - 5), file);
    struct stat sb;
    assert_int_not_equal(stat(html, &sb), 0); /* none yet: the server died */
    snprintf(err, sizeof err, "%s/server2.err", f->it.dir);
    const char *args[] = {"--scenarios", CRANE_SOURCE_DIR "/scenarios", "--data-dir", f->data,
                          NULL};
    assert_int_equal(it_server_start(&f->it.ps, &f->it.srv, args, err, 15.0), 0);
    assert_int_equal(it_file_wait_for(err, "was left by a process that is gone: incomplete", 10),
                     1);
    assert_incomplete_debrief(file, html);
    assert_int_equal(it_file_wait_for(err, "debrief written to ", 10), 1);
    assert_int_equal(it_server_stop(&f->it.ps, &f->it.srv, 10), 0);
}

/* A file that is not a recording gets a message naming it and exit status 1. */
static void debrief_of_a_broken_recording_names_the_file(void **state)
{
    fixture *f = *state;
    char bad[400], out[400], bin[512];
    assert_int_equal(it_tmpdir(f->it.dir, sizeof f->it.dir, "debrief-broken"), 0);
    snprintf(bad, sizeof bad, "%s/broken.crec", f->it.dir);
    FILE *fp = fopen(bad, "wb");
    assert_non_null(fp);
    fputs("this is not a recording\n", fp);
    fclose(fp);
    snprintf(out, sizeof out, "%s/broken.out", f->it.dir);
    it_bin(bin, sizeof bin, "crane-server");
    const char *db[] = {bin, "--debrief", bad, NULL};
    char err[400];
    snprintf(err, sizeof err, "%s/run.err", f->it.dir);
    pid_t pid = it_spawn(&f->it.ps, db, out, err);
    assert_int_gt(pid, 0);
    assert_int_equal(it_wait(&f->it.ps, pid, 30), 1);
    char *msg = it_read_file(err, NULL);
    assert_non_null(msg);
    if (!strstr(msg, "crane-server: --debrief: ") || !strstr(msg, bad))
        fail_msg("message: %s", msg);
    free(msg);
    struct stat sb;
    char html[450];
    snprintf(html, sizeof html, "%s/broken.html", f->it.dir);
    assert_int_not_equal(stat(html, &sb), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(debrief_of_a_broken_recording_names_the_file, setup,
                                        it_fixture_teardown),
        cmocka_unit_test_setup_teardown(debrief_of_a_crashed_session_scores_its_catalog_row, setup,
                                        it_fixture_teardown),
        cmocka_unit_test_setup_teardown(
            a_server_starting_after_a_crash_writes_the_crashed_sessions_debrief, setup,
            it_fixture_teardown),
        cmocka_unit_test_setup_teardown(
            a_scripted_session_is_scored_and_its_debrief_renders_in_a_browser, setup,
            it_fixture_teardown),
        cmocka_unit_test_setup_teardown(
            a_scripted_course_has_exactly_its_deductions_and_its_debrief_holds_them, setup,
            it_fixture_teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
