/*
 * test_render.c: the windowed client, checked through its pictures. Each case starts the
 * real crane-server on a copy of the default tower-crane scenario, scripted headless
 * clients (an operator lifting the bundle, a signal person), and the windowed crane-client
 * with --screenshot/--after under Xvfb and Mesa llvmpipe (CTest runs this program inside
 * xvfb-run with LIBGL_ALWAYS_SOFTWARE=1). Then it reads the PNG back and checks what the
 * picture must show:
 *   - the load is drawn where the camera math (gfx_camera_vantage_at + gfx_camera_viewproj,
 *     the client's own functions) projects the load position the operator's CSV gives for
 *     the screenshot's render time;
 *   - the capacity bar has the colour docs/operating.md promises for the capacity % it
 *     shows: green below 90 %, yellow from 90 % to 100 %, red (and CUT-OUT) at 100 % and
 *     above. The bands are written down here, not taken from the client's own colour
 *     function; the live lifts show one capacity in each band, and the HUD drawn in this
 *     process at chosen capacities either side of 90 % and of 100 % shows the edges;
 *   - every camera of the scenario gives a substantially different picture;
 *   - a hand signal sent by the signal person appears as the operator's banner;
 *   - the load casts its shadow on the ground where the sun puts it (the ground there is
 *     darker than the ground beside it), its landing point is marked (magenta) on the
 *     surface below it, and the ground's grid is there (a 10 m line, where the camera math
 *     projects it, is lighter than the ground beside it).
 * The images stay in the build folder (tests/render/images) as artifacts.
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

#define BASE_SCENARIO CRANE_SOURCE_DIR "/scenarios/s0-tower-lift.json"
#define IMG_DIR CRANE_RENDER_OUT
#define W 960
#define H 540

typedef struct {
    it_fixture it; /* the folder and the server */
    char scn_path[512];
    scenario *scn;
} fixture;

/* Writes the default scenario with the bundle's mass replaced (0: unchanged) into dir. */
static int write_scenario(fixture *f, double bundle_kg)
{
    size_t len = 0;
    char *text = it_read_file(BASE_SCENARIO, &len);
    if (!text)
        return -1;
    snprintf(f->scn_path, sizeof f->scn_path, "%s/scenario.json", f->it.dir);
    FILE *out = fopen(f->scn_path, "w");
    if (!out) {
        free(text);
        return -1;
    }
    /* the crane definition path is relative to the scenario's folder: make it absolute */
    const char *def = "\"../data/cranes/tower.json\"";
    const char *mass = "\"mass_kg\": 4000";
    for (const char *p = text; *p;) {
        if (strncmp(p, def, strlen(def)) == 0) {
            fprintf(out, "\"%s/data/cranes/tower.json\"", CRANE_SOURCE_DIR);
            p += strlen(def);
        } else if (bundle_kg > 0 && strncmp(p, mass, strlen(mass)) == 0) {
            fprintf(out, "\"mass_kg\": %.1f", bundle_kg);
            p += strlen(mass);
        } else {
            fputc(*p++, out);
        }
    }
    fclose(out);
    free(text);
    f->scn = calloc(1, sizeof *f->scn);
    char err[512];
    if (!f->scn || scenario_load_file(f->scn, f->scn_path, NULL, 0, NULL, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return -1;
    }
    return 0;
}

static int start(void **state, const char *name, double bundle_kg)
{
    fixture *f = it_fixture_open(sizeof *f, name);
    if (!f)
        return -1;
    mkdir(IMG_DIR, 0755);
    const char *args[] = {"--scenario", f->scn_path, NULL};
    if (write_scenario(f, bundle_kg) != 0 || it_fixture_serve(&f->it, args, 15.0) != 0) {
        free(f->scn);
        it_fixture_destroy(f);
        return -1;
    }
    *state = f;
    return 0;
}

static int setup_default(void **state)
{
    return start(state, "render", 0);
}
static int setup_heavy(void **state)
{
    return start(state, "render-heavy", 9100);
}
static int setup_over(void **state)
{
    return start(state, "render-over", 13000);
}

static int teardown(void **state)
{
    fixture *f = *state;
    if (f)
        free(f->scn);
    return it_fixture_teardown(state);
}

/* A headless client playing a script; returns its pid. */
static pid_t headless(fixture *f, const char *role, const char *name, const char *script_text)
{
    char script_path[512];
    snprintf(script_path, sizeof script_path, "%s/%s.script", f->it.dir, name);
    assert_int_equal(it_write_file(script_path, script_text), 0);
    const char *code =
        it_server_code(&f->it.srv, role, strcmp(role, "operator") == 0 ? "TC1" : NULL);
    assert_non_null(code);
    const char *extra[] = {"--script", script_path, "--rate", "30", "--quiet", NULL};
    pid_t p = it_client_start(&f->it.ps, f->it.srv.port, code, name, f->it.dir, extra);
    assert_cmp(p, >, 0);
    return p;
}

/* Starts a windowed client (camera may be NULL); returns its pid. */
static pid_t windowed(fixture *f, const char *role, const char *camera, const char *png,
                      double after)
{
    char bin[512], conn[64], after_s[32], size[32], err[600];
    it_bin(bin, sizeof bin, "crane-client");
    snprintf(conn, sizeof conn, "127.0.0.1:%u", (unsigned)f->it.srv.port);
    snprintf(after_s, sizeof after_s, "%.2f", after);
    snprintf(size, sizeof size, "%dx%d", W, H);
    snprintf(err, sizeof err, "%s.err", png);
    const char *code =
        it_server_code(&f->it.srv, role, strcmp(role, "operator") == 0 ? "TC1" : NULL);
    assert_non_null(code);
    const char *argv[24];
    int n = 0;
    argv[n++] = bin;
    argv[n++] = "--connect";
    argv[n++] = conn;
    argv[n++] = "--code";
    argv[n++] = code;
    argv[n++] = "--name";
    argv[n++] = role;
    argv[n++] = "--size";
    argv[n++] = size;
    argv[n++] = "--msaa";
    argv[n++] = "0";
    argv[n++] = "--screenshot";
    argv[n++] = png;
    argv[n++] = "--after";
    argv[n++] = after_s;
    if (camera) {
        argv[n++] = "--camera";
        argv[n++] = camera;
    }
    argv[n] = NULL;
    pid_t p = it_spawn(&f->it.ps, argv, NULL, err);
    assert_cmp(p, >, 0);
    return p;
}

static void wait_ok(fixture *f, pid_t p, const char *what)
{
    int st = it_wait(&f->it.ps, p, 60.0);
    if (st != 0)
        fprintf(stderr, "%s exited with %d\n", what, st);
    assert_int_equal(st, 0);
}

typedef struct {
    uint8_t *rgb;
    int w, h;
    double t, capacity_pct;
    int cutout, warning;
    char signal[80];
} shot;

static void shot_load(const char *png, shot *s)
{
    memset(s, 0, sizeof *s);
    assert_int_equal(gfx_png_read(png, &s->rgb, &s->w, &s->h), 0);
    char js[600];
    snprintf(js, sizeof js, "%s.json", png);
    char *text = it_read_file(js, NULL);
    assert_non_null(text);
    const char *p = strstr(text, "\"t\":");
    assert_non_null(p);
    s->t = atof(p + 4);
    p = strstr(text, "\"capacity_pct\":");
    assert_non_null(p);
    s->capacity_pct = atof(p + 15);
    p = strstr(text, "\"cutout\":");
    assert_non_null(p);
    s->cutout = atoi(p + 9);
    p = strstr(text, "\"warning\":");
    assert_non_null(p);
    s->warning = atoi(p + 10);
    p = strstr(text, "\"signal\":\"");
    assert_non_null(p);
    sscanf(p + 10, "%79[^\"]", s->signal);
    free(text);
}

static const uint8_t *px(const shot *s, int x, int y)
{
    if (x < 0)
        x = 0;
    if (y < 0)
        y = 0;
    if (x >= s->w)
        x = s->w - 1;
    if (y >= s->h)
        y = s->h - 1;
    return s->rgb + ((size_t)y * (size_t)s->w + (size_t)x) * 3;
}

/* The load's orange, lit or in shade: red well above green, blue nearly nothing. */
static int is_load(const uint8_t *c)
{
    return c[0] > 50 && c[0] > 1.7 * c[1] && c[0] > 3.0 * c[2] + 10;
}

/* Fraction of load-coloured pixels in a (2r+1)^2 square around (x, y). */
static double load_fraction(const shot *s, double x, double y, int r)
{
    int n = 0, k = 0;
    for (int dy = -r; dy <= r; dy++)
        for (int dx = -r; dx <= r; dx++, n++)
            k += is_load(px(s, (int)lround(x) + dx, (int)lround(y) + dy));
    return (double)k / n;
}

static int col(const it_csv *c, const char *name)
{
    int k = it_csv_col(c, name);
    if (k < 0)
        fprintf(stderr, "no column %s\n", name);
    assert_cmp(k, >=, 0);
    return k;
}

static void img_path(char *out, size_t n, const char *name)
{
    snprintf(out, n, "%s/%s.png", IMG_DIR, name);
}

/* Mean absolute difference per channel of two same-sized images, below the HUD's top band. */
static double image_diff(const shot *a, const shot *b)
{
    assert_int_equal(a->w, b->w);
    assert_int_equal(a->h, b->h);
    double sum = 0;
    size_t n = 0;
    for (int y = 300; y < a->h - 60; y += 2)
        for (int x = 0; x < a->w; x += 2) {
            const uint8_t *p = px(a, x, y), *q = px(b, x, y);
            for (int c = 0; c < 3; c++)
                sum += fabs((double)p[c] - q[c]);
            n += 3;
        }
    return sum / (double)n;
}

/* Projects p into the picture; fails, saying where p went, when it is not in it. */
static void project_into(const gfx_mat4 *vp, vec3 p, const shot *s, double *x, double *y)
{
    *x = *y = NAN;
    if (!gfx_project(vp, p, s->w, s->h, x, y)) {
        print_error("(%.2f, %.2f, %.2f) projects to (%.1f, %.1f), not into the %d x %d picture\n",
                    p.x, p.y, p.z, *x, *y, s->w, s->h);
        fail();
    }
}

/* The capacity bar's colour bands as docs/operating.md states them (the LMI panel: "green
 * below 90 %, yellow 90-100 % (with WARNING), red at 100 % and above"), written here and not
 * taken from the client: a test that asked hud_capacity_color() would pass with any bands. */
enum { BAND_GREEN, BAND_YELLOW, BAND_RED, BAND_NONE };
static const char *const band_names[] = {"green", "yellow", "red", "none of them"};

static int band(double pct)
{
    return pct >= 100 ? BAND_RED : pct >= 90 ? BAND_YELLOW : BAND_GREEN;
}

/* The band with the limiter's state (docs/operating.md: the bar takes the colour of the
 * state's label where the state is the graver, as in a cut-out at 98.5 % that the braking
 * margin or the hysteresis holds): red under CUT-OUT, at least yellow under WARNING. */
static int band_with_state(double pct, int warning, int cutout)
{
    int b = band(pct), s = cutout ? BAND_RED : warning ? BAND_YELLOW : BAND_GREEN;
    return b > s ? b : s;
}

/* Which band a pixel of the bar's fill is in: each is far from the others and from the
 * bar's dark grey background, so no colour is in two. Yellow includes amber. */
static int band_of_pixel(const uint8_t *c)
{
    if (c[1] > 150 && c[0] < 110 && c[2] < 110)
        return BAND_GREEN;
    if (c[0] > 180 && c[1] > 120 && c[2] < 90)
        return BAND_YELLOW;
    if (c[0] > 170 && c[1] < 90 && c[2] < 90)
        return BAND_RED;
    return BAND_NONE;
}

/* c, a pixel inside the bar's filled part (left of the percentage text), is in the band of
 * pct and the limiter's state; `what` names the picture in the message. */
static void check_bar_pixel_state(const uint8_t *c, double pct, int warning, int cutout,
                                  const char *what)
{
    int got = band_of_pixel(c), want = band_with_state(pct, warning, cutout);
    fprintf(stderr, "%s: capacity %.1f %%: bar pixel %u %u %u is %s, want %s\n", what, pct, c[0],
            c[1], c[2], band_names[got], band_names[want]);
    assert_string_equal(band_names[got], band_names[want]);
}

static void check_bar_pixel(const uint8_t *c, double pct, const char *what)
{
    check_bar_pixel_state(c, pct, pct >= 90, pct >= 100, what);
}

/* The bar of a screenshot has the colour of the capacity % the screenshot shows. */
static void check_capacity_bar(const shot *s, double pct)
{
    float x, y, bw, bh;
    hud_capacity_bar_rect(s->w, s->h, &x, &y, &bw, &bh);
    check_bar_pixel_state(px(s, (int)x + 3, (int)(y + bh * 0.5f)), pct, s->warning, s->cutout,
                          "screenshot");
}

/* The scripted operator lifts the bundle; an observer window at `camera` renders `after`
 * seconds of it into images/`image`.png (loaded into *s). Returns where the operator's CSV
 * had the load at the render time; *cap (if not NULL) gets the capacity % then. */
static vec3 lift_and_shoot(fixture *f, const char *script_text, const char *camera,
                           const char *image, double after, shot *s, double *cap)
{
    pid_t op = headless(f, "operator", "op", script_text);
    it_sleep(0.3);
    char png[512];
    img_path(png, sizeof png, image);
    pid_t win = windowed(f, "observer", camera, png, after);
    wait_ok(f, win, "windowed observer");
    it_term(op);
    it_wait(&f->it.ps, op, 10);

    shot_load(png, s);
    char csv_path[512];
    it_client_file(csv_path, sizeof csv_path, f->it.dir, "op", "csv");
    it_csv c;
    assert_int_equal(it_csv_read(csv_path, &c), 0);
    int tc = col(&c, "t");
    vec3 load = v3(it_csv_interp(&c, tc, s->t, col(&c, "bundle.x")),
                   it_csv_interp(&c, tc, s->t, col(&c, "bundle.y")),
                   it_csv_interp(&c, tc, s->t, col(&c, "bundle.z")));
    if (cap)
        *cap = it_csv_interp(&c, tc, s->t, col(&c, "TC1.capacity_pct"));
    it_csv_free(&c);
    return load;
}

/* The operator lifts the bundle off the truck and holds it; an observer window at the
 * "ground" vantage point: the load is where the projection says, the bar green. */
static void test_load_is_drawn_where_the_camera_projects_it(void **state)
{
    fixture *f = *state;
    shot s;
    double cap;
    vec3 load = lift_and_shoot(f, "0 lever TC1 hoist -1\n3.2 lever TC1 hoist 0\n40 end\n", "ground",
                               "load-ground", 5.0, &s, &cap);
    assert_false(isnan(load.x));
    fprintf(stderr, "render t %.3f: load at %.2f %.2f %.2f (lifted %.2f m)\n", s.t, load.x, load.y,
            load.z, load.z - 1.6);
    assert_cmp(load.z, >, 2.0); /* off the truck bed: the picture is of a lift */

    int v = -1;
    for (int i = 0; i < f->scn->n_vantages; i++)
        if (strcmp(f->scn->vantages[i].id, "ground") == 0)
            v = i;
    assert_cmp(v, >=, 0);
    /* a ground vantage point turns to watch the load: it looks at where the load is */
    gfx_camera cam = gfx_camera_vantage_at(f->scn, v, 0, load, 0, 0);
    gfx_mat4 vp = gfx_camera_viewproj(&cam, (double)s.w / s.h);
    double x, y;
    project_into(&vp, load, &s, &x, &y);
    double inside = load_fraction(&s, x, y, 4);
    fprintf(stderr, "load projects to (%.1f, %.1f): %.0f %% load colour\n", x, y, inside * 100);
    assert_cmp(inside, >, 0.8);
    /* 1.5 m above the load there is sky or sling, never the load */
    double x2, y2;
    project_into(&vp, v3(load.x, load.y, load.z + 1.5), &s, &x2, &y2);
    assert_cmp(load_fraction(&s, x2, y2, 4), <, 0.2);
    /* the load lifted: its old place on the truck bed shows no load any more */
    double x3, y3;
    if (gfx_project(&vp, v3(load.x, load.y, 1.3), s.w, s.h, &x3, &y3) && fabs(y3 - y) > 12)
        assert_cmp(load_fraction(&s, x3, y3, 2), <, 0.5);

    fprintf(stderr, "capacity: csv %.1f %%, hud %.1f %%\n", cap, s.capacity_pct);
    assert_near(cap, s.capacity_pct, 3.0);
    assert_cmp(s.capacity_pct, >, 20);
    assert_cmp(s.capacity_pct, <, 90);
    check_capacity_bar(&s, s.capacity_pct);
    /* no signal was given: no banner */
    float bx, by, bw, bh;
    hud_signal_banner_rect(s.w, s.h, &bx, &by, &bw, &bh);
    const uint8_t *b = px(&s, (int)bx + 8, (int)by + 8);
    if (b[2] > 150 && b[0] < 60) {
        print_error("no signal was given, but the banner's corner has its blue: %u %u %u\n", b[0],
                    b[1], b[2]);
        fail();
    }
    free(s.rgb);
}

static int cut_out_label_pixels(const shot *s)
{
    float x, y, bw, bh;
    hud_capacity_bar_rect(s->w, s->h, &x, &y, &bw, &bh);
    int red = 0;
    for (int yy = (int)(y + bh + 6); yy < (int)(y + bh + 30); yy++)
        for (int xx = (int)(x + bw - 110); xx < (int)(x + bw); xx++) {
            const uint8_t *c = px(s, xx, yy);
            red += c[0] > 180 && c[1] < 90 && c[2] < 90;
        }
    return red;
}

/* The operator lifts slowly and holds; the rope still bounces a few per cent, so two
 * windows take their pictures 0.7 s apart: each bar must have the colour of the % it
 * shows, and at least one picture must be in the band the load puts the crane in. */
static void lift_and_check_bar(fixture *f, const char *image, int want_band)
{
    pid_t op =
        headless(f, "operator", "op", "0 ramp TC1 hoist -0.4 2\n4 ramp TC1 hoist 0 2\n40 end\n");
    it_sleep(0.3);
    char png[2][512];
    pid_t win[2];
    for (int i = 0; i < 2; i++) {
        char name[64];
        snprintf(name, sizeof name, "%s-%d", image, i + 1);
        img_path(png[i], sizeof png[i], name);
        win[i] = windowed(f, "observer", "ground", png[i], 6.0 + 0.7 * i);
    }
    for (int i = 0; i < 2; i++)
        wait_ok(f, win[i], "windowed observer");
    it_term(op);
    it_wait(&f->it.ps, op, 10);
    int in_band = 0;
    for (int i = 0; i < 2; i++) {
        shot s;
        shot_load(png[i], &s);
        fprintf(stderr, "%s-%d: capacity %.1f %%, cut-out %d\n", image, i + 1, s.capacity_pct,
                s.cutout);
        check_capacity_bar(&s, s.capacity_pct);
        int red = cut_out_label_pixels(&s);
        fprintf(stderr, "CUT-OUT label: %d red pixels\n", red);
        if (s.cutout)
            assert_cmp(red, >, 40);
        else
            assert_cmp(red, <, 10);
        in_band += band(s.capacity_pct) == want_band && (want_band != BAND_RED || s.cutout);
        free(s.rgb);
    }
    assert_cmp(in_band, >=, 1);
}

/* The HUD drawn in this process (the client's hud_draw and renderer, a window of our own)
 * at capacities either side of each edge of the bands: the bar's fill is green up to
 * 89.9 %, yellow from 90 % to 99.9 %, red from 100 %. A live lift cannot stop at 89.9 %. */
static void test_capacity_bar_colour_changes_at_90_and_at_100_percent(void **state)
{
    (void)state;
    static const double pcts[] = {0,  20, 60,   85,  89,    89.9, 90,  90.1,
                                  95, 99, 99.9, 100, 100.1, 101,  115, 150};
    char err[512];
    win_window *win =
        win_create(&(win_config){.width = W, .height = H, .title = "test_render"}, err, sizeof err);
    if (!win)
        print_error("no window: %s\n", err);
    assert_non_null(win);
    gfx_renderer *ren = gfx_renderer_create(0, err, sizeof err);
    if (!ren)
        print_error("no renderer: %s\n", err);
    assert_non_null(ren);
    int ww, wh, fw, fh;
    win_size(win, &ww, &wh, &fw, &fh);
    assert_int_equal(fw, ww); /* no scaling under Xvfb: window pixels are framebuffer pixels */
    assert_int_equal(fh, wh);
    hud_font *font = calloc(1, sizeof *font);
    hud_batch *b = calloc(1, sizeof *b);
    gfx_scene *sc = calloc(1, sizeof *sc); /* nothing but the sky */
    uint8_t *rgb = malloc((size_t)fw * (size_t)fh * 3);
    assert_non_null(font);
    assert_non_null(b);
    assert_non_null(sc);
    assert_non_null(rgb);
    if (hud_font_load(font, NULL, err, sizeof err) == 0) /* the percentage text, as drawn */
        gfx_renderer_set_font(ren, font);
    b->font = font;
    gfx_camera cam = {.eye = v3(0, 0, 10),
                      .fwd = v3(1, 0, 0),
                      .up = v3(0, 0, 1),
                      .fovy_rad = 1.0,
                      .znear = 0.2,
                      .zfar = 3000};
    float x, y, bw, bh;
    hud_capacity_bar_rect(ww, wh, &x, &y, &bw, &bh);
    for (size_t i = 0; i < sizeof pcts / sizeof pcts[0]; i++) {
        static hud_info hi;
        memset(&hi, 0, sizeof hi);
        hi.w = ww;
        hi.h = wh;
        hi.role = ROLE_OPERATOR;
        hi.crane = 0;
        hi.capacity_pct = pcts[i];
        hi.warning = pcts[i] >= 90; /* as the limiter's flags would say */
        hi.cutout = pcts[i] >= 100;
        hi.has_chart = 1;
        hi.lmi_state = hud_lmi_state_of(1, hi.warning, hi.cutout, 0, 0);
        hud_draw(b, &hi);
        gfx_renderer_draw(ren, sc, &cam, fw, fh, b, ww, wh);
        gfx_renderer_read(ren, fw, fh, rgb); /* bottom row first */
        int row = fh - 1 - (int)(y + bh * 0.5f);
        const uint8_t *c = rgb + ((size_t)row * (size_t)fw + (size_t)((int)x + 3)) * 3;
        if (band_of_pixel(c) != band(pcts[i])) {
            char png[512], name[64];
            snprintf(name, sizeof name, "capacity-hud-%.1f", pcts[i]);
            img_path(png, sizeof png, name);
            gfx_png_write(png, rgb, fw, fh, 1);
            fprintf(stderr, "wrote %s\n", png);
        }
        check_bar_pixel(c, pcts[i], "hud");
        win_swap(win);
    }
    free(rgb);
    free(sc);
    free(b);
    hud_font_free(font);
    free(font);
    gfx_renderer_destroy(ren);
    win_destroy(win);
}

/* 9.1 t + 460 kg of hook and rigging against 10 t at 20 m: about 96 %: yellow. */
static void test_capacity_bar_is_yellow_between_90_and_100_percent(void **state)
{
    lift_and_check_bar(*state, "capacity-yellow", BAND_YELLOW);
}

/* 13 t: the limiter cuts out; the bar is red and says CUT-OUT. */
static void test_capacity_bar_is_red_with_cut_out_at_100_percent(void **state)
{
    lift_and_check_bar(*state, "capacity-red", BAND_RED);
}

/* Every camera the scenario names gives its own picture. */
static void test_every_camera_gives_a_different_view(void **state)
{
    fixture *f = *state;
    const char *names[] = {"cab", "ground", "roof", "overview", "follow", "free"};
    enum { N = sizeof names / sizeof names[0] };
    char png[N][512];
    pid_t pid[N];
    for (int i = 0; i < N; i++) {
        char img[64];
        snprintf(img, sizeof img, "camera-%s", names[i]);
        img_path(png[i], sizeof png[i], img);
        pid[i] = windowed(f, "observer", names[i], png[i], 1.0);
        if (i % 2 == 1) { /* two at a time on a small machine */
            wait_ok(f, pid[i - 1], "windowed observer");
            wait_ok(f, pid[i], "windowed observer");
        }
    }
    shot s[N];
    for (int i = 0; i < N; i++)
        shot_load(png[i], &s[i]);
    for (int i = 0; i < N; i++)
        for (int j = i + 1; j < N; j++) {
            double d = image_diff(&s[i], &s[j]);
            fprintf(stderr, "%s vs %s: mean difference %.1f\n", names[i], names[j], d);
            assert_cmp(d, >, 8.0);
        }
    for (int i = 0; i < N; i++)
        free(s[i].rgb);
}

/* A signal person gives SWING LEFT; the operator's window shows it as a big banner. */
static void test_hand_signal_appears_on_the_operators_screen(void **state)
{
    fixture *f = *state;
    char png[512], err[600];
    img_path(png, sizeof png, "operator-signal");
    pid_t win = windowed(f, "operator", NULL, png, 4.0);
    /* a late joiner does not see earlier events: signal once the operator is in, and keep
     * signalling as a signal person does (the server lists a joiner a little after its
     * welcome, slower still under ASan) */
    snprintf(err, sizeof err, "%s.err", png);
    assert_int_equal(it_file_wait_for(err, "joined session", 15.0), 1);
    pid_t sig =
        headless(f, "signal", "sig",
                 "0.5 signal SWING_LEFT\n1.2 signal SWING_LEFT\n1.9 signal SWING_LEFT\n30 end\n");
    wait_ok(f, win, "windowed operator");
    it_term(sig);
    it_wait(&f->it.ps, sig, 10);
    shot s;
    shot_load(png, &s);
    assert_string_equal(s.signal, "SWING_LEFT");
    float bx, by, bw, bh, want[4];
    hud_signal_banner_rect(s.w, s.h, &bx, &by, &bw, &bh);
    hud_signal_color(SIG_SWING_LEFT, want);
    /* the banner's corners (the text is centred) have the banner colour */
    int ok = 0, n = 0;
    for (int i = 0; i < 4; i++) {
        int x = (int)(bx + (i % 2 ? bw - 10 : 10)), y = (int)(by + (i / 2 ? bh - 4 : 6));
        const uint8_t *c = px(&s, x, y);
        n++;
        ok += c[2] > 150 && c[0] < 60 && c[1] < 130;
    }
    fprintf(stderr, "banner: %d of %d corners in the signal colour\n", ok, n);
    assert_int_equal(ok, n);
    /* and the banner is big: at least 90 px tall for the operator */
    assert_cmp(bh, >=, 90);
    free(s.rgb);
}

/* Mean luminance of a (2r+1)^2 square; *load_share gets the share of load-coloured pixels. */
static double luminance(const shot *s, double x, double y, int r, double *load_share)
{
    double sum = 0;
    int n = 0, k = 0;
    for (int dy = -r; dy <= r; dy++)
        for (int dx = -r; dx <= r; dx++, n++) {
            const uint8_t *c = px(s, (int)lround(x) + dx, (int)lround(y) + dy);
            sum += 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2];
            k += is_load(c);
        }
    if (load_share)
        *load_share = (double)k / n;
    return sum / n;
}

/* The landing mark's magenta (plumb line and cross), lit or fogged. */
static int is_mark(const uint8_t *c)
{
    return c[0] > 120 && c[2] > 70 && c[1] < 0.6 * c[0] && c[1] < 0.8 * c[2];
}

/* The operator hoists the bundle well clear of the truck bed: from the "overview" camera,
 * the ground where the sun projects the load's centre is in shadow (darker than bare
 * ground 4 m west of it, which is lit), and the landing mark is on the bed below the load. */
static void test_load_casts_a_shadow_on_the_ground_below_it(void **state)
{
    fixture *f = *state;
    shot s;
    /* hoisted 10.5 s (about 11 m up): a 250 ms stall of the operator's client on a busy
     * machine (the deadman puts the levers to neutral) left the bundle at 8.5 m after 7 s,
     * where its ground shadow lies against the truck bed's side in this view */
    vec3 load = lift_and_shoot(f, "0 lever TC1 hoist -1\n10.5 lever TC1 hoist 0\n40 end\n",
                               "overview", "load-shadow", 12.5, &s, NULL);
    assert_false(isnan(load.x));
    fprintf(stderr, "render t %.3f: load at %.2f %.2f %.2f\n", s.t, load.x, load.y, load.z);
    assert_cmp(load.z, >, 5.0); /* high enough for its shadow to fall beside the truck bed */

    int v = -1;
    for (int i = 0; i < f->scn->n_vantages; i++)
        if (strcmp(f->scn->vantages[i].id, "overview") == 0)
            v = i;
    assert_cmp(v, >=, 0);
    /* a high overview (25 m up) keeps to its look_at; only a person on the ground turns to
     * follow the load */
    gfx_camera cam = gfx_camera_vantage_at(f->scn, v, 0, f->scn->vantages[v].look_at, 0, 0);
    gfx_mat4 vp = gfx_camera_viewproj(&cam, (double)s.w / s.h);
    vec3 sh = gfx_shadow_point(load, f->scn->ground_z);
    vec3 ref = v3(sh.x - 4.0, sh.y, sh.z); /* west of the shadow, away from the truck */
    double xs, ys, xr, yr, share_s, share_r;
    project_into(&vp, sh, &s, &xs, &ys);
    project_into(&vp, ref, &s, &xr, &yr);
    double ls = luminance(&s, xs, ys, 2, &share_s), lr = luminance(&s, xr, yr, 2, &share_r);
    fprintf(stderr,
            "shadow point %.2f %.2f -> (%.1f, %.1f) luminance %.1f; bare ground 4 m west -> "
            "(%.1f, %.1f) luminance %.1f; ratio %.2f\n",
            sh.x, sh.y, xs, ys, ls, xr, yr, lr, ls / lr);
    /* ground, not the load in front of it */
    assert_cmp(share_s, <, 0.1);
    assert_cmp(share_r, <, 0.1);
    assert_cmp(lr, >, 60);       /* the reference is lit ground */
    assert_cmp(ls, <, 0.8 * lr); /* the shadow darkens the ground */

    /* the ground's scale: beside that bare ground, the 10 m grid line nearest to it (x a
     * multiple of 10) is lighter than the ground 2.5 m from it, midway between 1 m lines */
    double gx = 10.0 * floor(ref.x / 10.0 + 0.5);
    double xl, yl, xg, yg;
    project_into(&vp, v3(gx, ref.y, ref.z), &s, &xl, &yl);
    project_into(&vp, v3(gx - 2.5, ref.y, ref.z), &s, &xg, &yg);
    double lmax = 0;
    for (int dy = -1; dy <= 1; dy++)
        for (int dx = -1; dx <= 1; dx++) {
            double l = luminance(&s, xl + dx, yl + dy, 0, NULL);
            lmax = l > lmax ? l : lmax;
        }
    double lg = luminance(&s, xg, yg, 1, NULL);
    fprintf(stderr,
            "10 m line x = %.0f -> (%.1f, %.1f) luminance %.1f (brightest of 3 x 3); "
            "ground 2.5 m beside it -> (%.1f, %.1f) luminance %.1f\n",
            gx, xl, yl, lmax, xg, yg, lg);
    assert_cmp(lmax, >, 1.25 * lg);

    /* the landing point: magenta at the projection of the surface point below the load */
    double zs = gfx_scene_surface_z(f->scn, load.x, load.y, load.z);
    double xm, ym;
    project_into(&vp, v3(load.x, load.y, zs + 0.03), &s, &xm, &ym);
    int mark = 0;
    for (int dy = -4; dy <= 4; dy++)
        for (int dx = -4; dx <= 4; dx++)
            mark += is_mark(px(&s, (int)lround(xm) + dx, (int)lround(ym) + dy));
    fprintf(stderr, "landing mark at z %.2f -> (%.1f, %.1f): %d magenta pixels of 81\n", zs, xm, ym,
            mark);
    assert_cmp(zs, >, 1.0); /* the truck bed's top */
    assert_cmp(mark, >=, 3);
    free(s.rgb);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_capacity_bar_colour_changes_at_90_and_at_100_percent),
        cmocka_unit_test_setup_teardown(test_load_is_drawn_where_the_camera_projects_it,
                                        setup_default, teardown),
        cmocka_unit_test_setup_teardown(test_every_camera_gives_a_different_view, setup_default,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_hand_signal_appears_on_the_operators_screen,
                                        setup_default, teardown),
        cmocka_unit_test_setup_teardown(test_load_casts_a_shadow_on_the_ground_below_it,
                                        setup_default, teardown),
        cmocka_unit_test_setup_teardown(test_capacity_bar_is_yellow_between_90_and_100_percent,
                                        setup_heavy, teardown),
        cmocka_unit_test_setup_teardown(test_capacity_bar_is_red_with_cut_out_at_100_percent,
                                        setup_over, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
