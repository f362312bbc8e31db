/*
 * test_render_views.c: the views and the LMI panel (issue 18), drawn in this process with
 * the client's own scene, cameras, HUD and renderer under Xvfb and llvmpipe, on the
 * scenarios' initial states (a world made from the scenario file, quantised as a snapshot
 * would be). What each picture must show, with the references written here:
 *   - the cab view shows the boom or jib: points along the crane's boom / jib part project
 *     into the frame and the picture there has the crane's yellow;
 *   - from each raised vantage point (s0 `roof`, s4 `platform`) the landing target projects
 *     inside the frame, the straight line from the eye to it crosses no obstacle box (a
 *     slab test written here, against every structure and support of the scenario) and the
 *     target pad's green is in the picture there; walking along the edge keeps the eye on
 *     the roof at standing height;
 *   - a ground vantage point looks at the load;
 *   - the hook camera's inset looks straight down from the trolley onto the load;
 *   - the compass rose lies in a clear spot with its red arm to the north (+y), the one
 *     convention (x east, y north) the scenarios' tasks use;
 *   - the task briefing's lift plan on s4 is seed 004's (51,717 kg, 58,500 kg at the next
 *     longer row, 88.4 %), and the target's tolerance ring is drawn on the pad;
 *   - messages: a repeat is one line with a count, the log keeps the newest 64, the screen
 *     shows the newest three and nothing after they faded, F2's log more;
 *   - PAUSED is drawn, in yellow, for an operator;
 *   - the capacity bar is red whenever the label says CUT-OUT (never yellow under it), the
 *     percentage is white with a dark outline over any fill, and LMI FAILED is shown.
 *   - the load chart panel marks the row the chart code (sim_chart_capacity) rates the radius
 *     with, and that row's text is the row of the crane definition's JSON (read here with
 *     cJSON) that the next-longer-radius rule picks, for both of the LR 1600's charts.
 *   - shadows fall on the tops of the building, the truck bed and the pad (a pixel where
 *     the load's shadow falls by a plane-and-ray computation here is darker with the load
 *     than without), and so does the load's shadow on the building's sunlit side and on the
 *     tower crane's mast, and a rope 300 m away is a continuous line.
 *   - the hook camera's label strip does not overlap the signal banner or the two lines
 *     under it at any window width from 640 px (the layout's rectangles), and at 640x480
 *     each box drawn has its own pixels: the banner's red, the label's grey on its frame;
 *   - the signal inset shows each signal person of s0 and s4 at least 80 pixels tall (the
 *     figure's feet and hard hat projected) and in view (its vest's colour there);
 *   - s5's deck target (`"on_deck": true`) is drawn where the heaving deck has it: its pad and
 *     its tolerance marks 1 m up a quarter period into the 1 m / 10 s heave and 1 m down
 *     three quarters in (A sin(2 pi t / T), written here), none left at the level deck's
 *     place, the briefing's height to it measured from there, and from the `deck` vantage
 *     point the pad's green is where the raised pad projects;
 *   - on s1 (two cranes on one beam) the tandem panel, the signal banner and its lines, the
 *     hook camera's label, the LMI panel and, inside it, HALT, the state word with LMI
 *     FAILED's frame and each of the operator's four switch slots keep clear of each other
 *     at every window width from 640 px (the layout's rectangles), and at 640x480 each box
 *     drawn has its own pixels: the banner's red, the tandem panel's dark backing with its
 *     white lines, the frame's purple only in the state word's box, each switch's colour
 *     in its slot.
 * The images stay in the build folder (tests/render/images) as artifacts.
 */
#include "client.h"
#include "gfx_local.h"

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "../support/asserts.h"

#include <cjson/cJSON.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define IMG_DIR CRANE_RENDER_OUT
#define W 960
#define H 540

typedef struct {
    win_window *win;
    gfx_renderer *ren;
    hud_font *font;
    hud_batch *batch;
    gfx_scene *scene;
    uint8_t *rgb; /* the last picture, top row first */
    scenario *scn;
    proto_view *view;
} rig;

static rig R;

static int setup(void **state)
{
    (void)state;
    char err[512];
    mkdir(IMG_DIR, 0755);
    R.win = win_create(&(win_config){.width = W, .height = H, .title = "test_render_views"}, err,
                       sizeof err);
    if (!R.win) {
        fprintf(stderr, "no window: %s\n", err);
        return -1;
    }
    R.ren = gfx_renderer_create(0, err, sizeof err);
    if (!R.ren) {
        fprintf(stderr, "no renderer: %s\n", err);
        return -1;
    }
    R.font = calloc(1, sizeof *R.font);
    R.batch = calloc(1, sizeof *R.batch);
    R.scene = calloc(1, sizeof *R.scene);
    R.rgb = malloc((size_t)W * H * 3);
    R.scn = calloc(1, sizeof *R.scn);
    R.view = calloc(1, sizeof *R.view);
    if (!R.font || !R.batch || !R.scene || !R.rgb || !R.scn || !R.view)
        return -1;
    if (hud_font_load(R.font, NULL, err, sizeof err) != 0) {
        fprintf(stderr, "font: %s\n", err);
        return -1;
    }
    gfx_renderer_set_font(R.ren, R.font);
    R.batch->font = R.font;
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    gfx_renderer_destroy(R.ren);
    win_destroy(R.win);
    hud_font_free(R.font);
    free(R.font);
    free(R.batch);
    free(R.scene);
    free(R.rgb);
    free(R.scn);
    free(R.view);
    return 0;
}

/* Loads a scenario and makes the view of its initial state, as a snapshot carries it. */
static void load(const char *file)
{
    char path[512], err[512];
    snprintf(path, sizeof path, "%s/scenarios/%s", CRANE_SOURCE_DIR, file);
    memset(R.scn, 0, sizeof *R.scn);
    int rc = scenario_load_file(R.scn, path, NULL, 0, NULL, err, sizeof err);
    if (rc != 0)
        print_error("%s\n", err);
    assert_int_equal(rc, 0);
    world *w = world_create(R.scn);
    assert_non_null(w);
    proto_state *ps = calloc(1, sizeof *ps);
    assert_non_null(ps);
    proto_state_from_world(ps, R.scn, world_get_state(w), NULL);
    proto_state_to_view(ps, R.scn, R.view);
    free(ps);
    world_destroy(w);
    gfx_scene_build(R.scene, R.scn);
    R.scene->signal = -1;
    R.scene->hide_vantage = -1;
}

static void read_and_save(const char *name);

/* Draws the scene from cam (and the batch b, may be NULL) and reads it into R.rgb (top row
 * first); saves it as images/name.png. */
static void draw(const gfx_camera *cam, const hud_batch *b, const char *name)
{
    gfx_scene_update(R.scene, R.scn, R.view, 0.0);
    gfx_renderer_draw(R.ren, R.scene, cam, W, H, b, W, H);
    read_and_save(name);
}

/* Reads what was drawn into R.rgb (top row first) and saves it as images/name.png. */
static void read_and_save(const char *name)
{
    static uint8_t up[W * H * 3];
    gfx_renderer_read(R.ren, W, H, up);
    for (int y = 0; y < H; y++)
        memcpy(R.rgb + (size_t)y * W * 3, up + (size_t)(H - 1 - y) * W * 3, (size_t)W * 3);
    char png[512];
    snprintf(png, sizeof png, "%s/%s.png", IMG_DIR, name);
    gfx_png_write(png, R.rgb, W, H, 0);
    win_swap(R.win);
}

static const uint8_t *px(int x, int y)
{
    x = x < 0 ? 0 : x >= W ? W - 1 : x;
    y = y < 0 ? 0 : y >= H ? H - 1 : y;
    return R.rgb + ((size_t)y * W + (size_t)x) * 3;
}

/* The cranes' structure yellow (0.93, 0.77, 0.10), lit or in shade: green close to red, blue
 * far below both. The load's orange has green under 0.45 of red. */
static int is_crane(const uint8_t *c)
{
    return c[0] > 60 && c[1] > 0.62 * c[0] && c[1] < 1.05 * c[0] && c[2] < 0.45 * c[1];
}

/* The target pad's green (0.10, 0.80, 0.30). */
static int is_target(const uint8_t *c)
{
    return c[1] > 80 && c[1] > 1.6 * c[0] && c[1] > 1.4 * c[2];
}

static int count_in(int (*pred)(const uint8_t *), double x, double y, int r)
{
    int k = 0;
    for (int dy = -r; dy <= r; dy++)
        for (int dx = -r; dx <= r; dx++)
            k += pred(px((int)lround(x) + dx, (int)lround(y) + dy));
    return k;
}

static int camera_index(const gfx_camlist *cl, const char *name)
{
    int i = gfx_camlist_find(cl, name);
    if (i < 0)
        print_error("no camera %s\n", name);
    assert_int_ge(i, 0);
    return i;
}

/* The crane part that is the boom or jib: a structure in a frame past the slew axis with
 * the longest box. */
static const part_def *boom_part(const crane_def *c)
{
    const part_def *best = NULL;
    double len = 0;
    for (int i = 0; i < c->n_parts; i++) {
        const part_def *p = &c->parts[i];
        double l = fmax(p->half.x, fmax(p->half.y, p->half.z));
        int moving = p->frame >= 0 && (c->radius_axis < 0 || p->frame >= c->radius_axis);
        if (p->kind == PART_STRUCTURE && moving && l > len && strstr(p->id, "mast") == NULL &&
            strstr(p->id, "counter") == NULL) {
            best = p;
            len = l;
        }
    }
    return best;
}

static void check_cab_shows_boom(const char *file)
{
    load(file);
    static gfx_camlist cl;
    gfx_camlist_init(&cl, R.scn);
    int ci = camera_index(&cl, "cab");
    const crane_def *c = &R.scn->cranes[0];
    const part_def *bp = boom_part(c);
    assert_non_null(bp);
    gfx_camera cam = gfx_cam_compute(&cl.cam[ci], R.scn, R.view, 0.0);
    char name[64];
    snprintf(name, sizeof name, "cab-%.2s", file);
    draw(&cam, NULL, name);
    gfx_mat4 vp = gfx_camera_viewproj(&cam, (double)W / H);
    /* points along the part's longest axis, in the frame of the view's axes */
    xform f = sim_kin_frame_at(R.scn, 0, R.view->q[0], 0.0, bp->frame);
    int axis = bp->half.x >= bp->half.y && bp->half.x >= bp->half.z ? 0
               : bp->half.y >= bp->half.z                           ? 1
                                                                    : 2;
    int inside = 0, seen = 0;
    for (int k = 1; k < 20; k++) {
        double u = -1 + 2.0 * k / 20;
        vec3 lp = bp->center;
        if (axis == 0)
            lp.x += u * bp->half.x;
        else if (axis == 1)
            lp.y += u * bp->half.y;
        else
            lp.z += u * bp->half.z;
        vec3 p = gfx_xapply(&f, lp);
        double x, y;
        if (!gfx_project(&vp, p, W, H, &x, &y))
            continue;
        inside++;
        seen += count_in(is_crane, x, y, 3) >= 5;
    }
    int total = 0;
    for (int y = 0; y < H; y += 2)
        for (int x = 0; x < W; x += 2)
            total += is_crane(px(x, y));
    printf("%s cab (%s): eye %.2f %.2f %.2f fwd %.2f %.2f %.2f: %d of 19 points of '%s' in "
           "the frame, %d of them on crane yellow; %.1f %% of the picture crane yellow\n",
           file, c->id, cam.eye.x, cam.eye.y, cam.eye.z, cam.fwd.x, cam.fwd.y, cam.fwd.z, inside,
           bp->id, seen, 100.0 * total / ((W / 2) * (H / 2)));
    assert_int_ge(inside, 3);
    assert_int_ge(seen, 3);
}

static void test_the_cab_view_shows_the_tower_cranes_jib(void **state)
{
    (void)state;
    check_cab_shows_boom("s0-tower-lift.json");
}

static void test_the_cab_view_shows_the_crawlers_boom(void **state)
{
    (void)state;
    check_cab_shows_boom("s4-lr1600-capacity.json");
}

static void test_the_cab_view_shows_the_knuckle_booms_jib(void **state)
{
    (void)state;
    check_cab_shows_boom("s5-knuckle-heave.json");
}

/* 1 when the segment a-b passes through obstacle o's box (slabs in the box's frame). */
static int segment_hits_box(const obstacle_def *o, vec3 a, vec3 b)
{
    double c = cos(-o->yaw), s = sin(-o->yaw);
    double ax = a.x - o->center.x, ay = a.y - o->center.y, bx = b.x - o->center.x,
           by = b.y - o->center.y;
    double p0[3] = {c * ax - s * ay, s * ax + c * ay, a.z - o->center.z};
    double p1[3] = {c * bx - s * by, s * bx + c * by, b.z - o->center.z};
    double h[3] = {o->half.x, o->half.y, o->half.z};
    double t0 = 0, t1 = 1;
    for (int i = 0; i < 3; i++) {
        double d = p1[i] - p0[i];
        if (fabs(d) < 1e-12) {
            if (p0[i] < -h[i] || p0[i] > h[i])
                return 0;
            continue;
        }
        double ta = (-h[i] - p0[i]) / d, tb = (h[i] - p0[i]) / d;
        if (ta > tb) {
            double t = ta;
            ta = tb;
            tb = t;
        }
        t0 = fmax(t0, ta);
        t1 = fmin(t1, tb);
        if (t0 > t1)
            return 0;
    }
    return 1;
}

/* The first obstacle the line from eye to p crosses, or -1. */
static int occluder(vec3 eye, vec3 p)
{
    for (int o = 0; o < R.scn->n_obstacles; o++)
        if (segment_hits_box(&R.scn->obstacles[o], eye, p))
            return o;
    return -1;
}

static void check_vantage_sees_target(const char *file, const char *vantage)
{
    load(file);
    static gfx_camlist cl;
    gfx_camlist_init(&cl, R.scn);
    int ci = camera_index(&cl, vantage);
    int v = cl.cam[ci].index;
    assert_int_ge(gfx_vantage_platform(R.scn, v), 0); /* it is a raised one */
    const target_def *tg = &R.scn->targets[0];
    /* the pad's top surface, where the load is set (the target is its centre of mass) */
    vec3 h = tg->load >= 0 ? R.scn->bodies[tg->load].half : v3(1, 1, 0.5);
    vec3 pad = v3(tg->position.x, tg->position.y, tg->position.z - h.z + 0.03);
    const vantage_def *vd = &R.scn->vantages[v];
    int old = occluder(vd->position, pad);
    printf("%s %s: from the scenario's position (%.1f %.1f %.1f) the target is %s%s\n", file,
           vantage, vd->position.x, vd->position.y, vd->position.z,
           old >= 0 ? "hidden by " : "in view", old >= 0 ? R.scn->obstacles[old].id : "");
    gfx_camera cam = gfx_cam_compute(&cl.cam[ci], R.scn, R.view, 0.0);
    char name[64];
    snprintf(name, sizeof name, "vantage-%s", vantage);
    draw(&cam, NULL, name);
    gfx_mat4 vp = gfx_camera_viewproj(&cam, (double)W / H);
    double x, y;
    int in = gfx_project(&vp, pad, W, H, &x, &y);
    int hit = occluder(cam.eye, pad);
    int green = in ? count_in(is_target, x, y, 3) : 0;
    printf("  eye (%.2f %.2f %.2f): the target projects to (%.0f, %.0f) %s the frame, %s, %d "
           "of 49 pixels there the pad's green\n",
           cam.eye.x, cam.eye.y, cam.eye.z, x, y, in ? "inside" : "OUTSIDE",
           hit >= 0 ? R.scn->obstacles[hit].id : "nothing in the way", green);
    assert_int_equal(in, 1);
    if (hit >= 0)
        print_error("the line of sight crosses obstacle %s\n", R.scn->obstacles[hit].id);
    assert_int_equal(hit, -1);
    assert_int_ge(green, 25);

    /* walking all the way round the edge: on the top, at standing height, never off it */
    const obstacle_def *ob = &R.scn->obstacles[gfx_vantage_platform(R.scn, v)];
    for (double walk = -60; walk <= 60; walk += 1.5) {
        vec3 e = gfx_vantage_eye(R.scn, v, walk);
        double c = cos(-ob->yaw), s = sin(-ob->yaw);
        double dx = e.x - ob->center.x, dy = e.y - ob->center.y;
        assert_le(fabs(c * dx - s * dy), ob->half.x);
        assert_le(fabs(s * dx + c * dy), ob->half.y);
        assert_near(e.z, ob->center.z + ob->half.z + 1.7, 1e-9);
    }
}

static void test_from_the_s0_roof_the_landing_pad_is_in_view(void **state)
{
    (void)state;
    check_vantage_sees_target("s0-tower-lift.json", "roof");
}

static void test_from_the_s4_platform_the_foundation_is_in_view(void **state)
{
    (void)state;
    check_vantage_sees_target("s4-lr1600-capacity.json", "platform");
}

static void test_a_ground_vantage_point_looks_at_the_load(void **state)
{
    (void)state;
    load("s0-tower-lift.json");
    static gfx_camlist cl;
    gfx_camlist_init(&cl, R.scn);
    int ci = camera_index(&cl, "ground");
    int b = gfx_scene_first_load(R.scn);
    R.view->x[b].x += 3.0; /* the load has moved off the pick-up point */
    gfx_camera cam = gfx_cam_compute(&cl.cam[ci], R.scn, R.view, 0.0);
    vec3 d = gfx_v3norm(gfx_v3sub(R.view->x[b], cam.eye));
    double cosang = gfx_v3dot(d, cam.fwd);
    printf("ground vantage: the load is %.4f deg off the view's centre\n",
           acos(fmin(1.0, cosang)) * 57.29577951308232);
    assert_near(cosang, 1.0, 1e-9);
}

/* A HUD for crane 0 of the loaded scenario. */
static void hud_for(hud_info *hi, double pct, int warning, int cutout, int failed)
{
    memset(hi, 0, sizeof *hi);
    hi->w = W;
    hi->h = H;
    hi->role = ROLE_OPERATOR;
    hi->crane = 0;
    hi->scn = R.scn;
    hi->has_chart = 1;
    hi->has_radius = 1;
    hi->capacity_pct = pct;
    hi->warning = warning;
    hi->cutout = cutout;
    hi->lmi_state = hud_lmi_state_of(1, warning, cutout, 0, failed);
}

/* The load's orange (0.95, 0.38, 0.04), lit or in shade. */
static int is_load(const uint8_t *c)
{
    return c[0] > 50 && c[0] > 1.7 * c[1] && c[0] > 3.0 * c[2] + 10;
}

static void test_the_hook_camera_inset_looks_down_on_the_load(void **state)
{
    (void)state;
    load("s0-tower-lift.json");
    static gfx_camlist cl;
    gfx_camlist_init(&cl, R.scn);
    gfx_camera cam = gfx_cam_compute(&cl.cam[camera_index(&cl, "cab")], R.scn, R.view, 0.0);
    int x, y, w, h;
    gfx_hook_inset_rect(W, H, &x, &y, &w, &h);
    gfx_camera hc = gfx_camera_hook(R.scn, 0, R.view, 0.0);
    gfx_scene_update(R.scene, R.scn, R.view, 0.0);
    gfx_renderer_draw(R.ren, R.scene, &cam, W, H, NULL, W, H);
    gfx_renderer_draw_inset(R.ren, R.scene, &hc, x, y, w, h, W, H);
    read_and_save("hook-camera");
    /* the bundle hangs (rests) straight below the trolley: the middle of the inset */
    int b = gfx_scene_first_load(R.scn);
    gfx_mat4 vp = gfx_camera_viewproj(&hc, (double)w / h);
    double lx, ly;
    assert_int_equal(gfx_project(&vp, R.view->x[b], w, h, &lx, &ly), 1);
    int inside = count_in(is_load, x + lx, y + ly, 4);
    printf("hook camera: eye %.2f %.2f %.2f; the bundle at (%.0f, %.0f) of the %dx%d inset: %d "
           "of 81 pixels orange\n",
           hc.eye.x, hc.eye.y, hc.eye.z, lx, ly, w, h, inside);
    assert_near(hc.fwd.z, -1.0, 1e-9); /* straight down */
    /* the sling legs run over the bundle's centre line, and as lines they are drawn at least
     * GFX_LINE_MIN_PX wide (about two of the nine columns here): 56 of 81 were orange with
     * them, 60-66 when they were thinner than a pixel */
    assert_int_ge(inside, 50);
}

/* The rose's red north arm (0.85, 0.12, 0.10) and its white arms. */
static int is_rose_red(const uint8_t *c)
{
    return c[0] > 110 && c[1] < 0.45 * c[0] && c[2] < 0.45 * c[0];
}

static void test_the_scene_has_a_compass_rose_with_north_along_y(void **state)
{
    (void)state;
    load("s0-tower-lift.json");
    vec3 p = gfx_scene_compass(R.scn);
    /* from 25 m south-west and 30 m up, looking at the rose */
    vec3 eye = v3(p.x - 18, p.y - 18, p.z + 30);
    gfx_camera cam = {.eye = eye,
                      .fwd = gfx_v3norm(gfx_v3sub(p, eye)),
                      .up = v3(0, 0, 1),
                      .fovy_rad = 0.6,
                      .znear = 0.2,
                      .zfar = 3000};
    draw(&cam, NULL, "compass-rose");
    gfx_mat4 vp = gfx_camera_viewproj(&cam, (double)W / H);
    double nx, ny, sx, sy, ex, ey;
    assert_int_equal(gfx_project(&vp, v3(p.x, p.y + 2.2, p.z), W, H, &nx, &ny), 1);
    assert_int_equal(gfx_project(&vp, v3(p.x, p.y - 1.2, p.z), W, H, &sx, &sy), 1);
    assert_int_equal(gfx_project(&vp, v3(p.x + 1.2, p.y, p.z), W, H, &ex, &ey), 1);
    int red_n = count_in(is_rose_red, nx, ny, 2), red_s = count_in(is_rose_red, sx, sy, 2),
        red_e = count_in(is_rose_red, ex, ey, 2);
    printf("compass rose at %.1f %.1f: red pixels 2.2 m north of its centre %d, 1.2 m south %d, "
           "1.2 m east %d (of 25)\n",
           p.x, p.y, red_n, red_s, red_e);
    assert_int_ge(red_n, 12);
    assert_int_le(red_s, 2);
    assert_int_le(red_e, 2);
    /* nothing of the site within 5 m of it */
    for (int o = 0; o < R.scn->n_obstacles; o++) {
        const obstacle_def *ob = &R.scn->obstacles[o];
        assert_gt(
            fmax(fabs(p.x - ob->center.x) - ob->half.x, fabs(p.y - ob->center.y) - ob->half.y),
            4.99);
    }
}

static int is_white(const uint8_t *c)
{
    return c[0] > 200 && c[1] > 200 && c[2] > 190;
}

/* s4's lift plan against seed 004 as the scenario's notes give it: 51,717 kg at 35.1 m,
 * 58,500 kg at 36 m (the next longer row), 88.4 %; the briefing panel is drawn, and its
 * tolerance ring lies on the foundation round the set point. */
static void test_the_task_briefing_gives_the_lift_plan_and_draws_the_tolerance(void **state)
{
    (void)state;
    load("s4-lr1600-capacity.json");
    static hud_info hi;
    hud_for(&hi, 88.4, 0, 0, 0);
    hi.brief.open = 1;
    hud_briefing_fill(&hi.brief, R.scn, R.view, 0, 0.0);
    const hud_briefing *br = &hi.brief;
    printf("s4 plan: %.0f kg, pick %.2f m, set %.2f m, critical %.2f m: %.0f kg rated, %.2f %%; "
           "task '%s'\n",
           br->load_kg, br->pick_r, br->set_r, br->crit_r, br->crit_cap_kg, br->crit_pct, br->task);
    assert_int_equal(br->has_plan, 1);
    assert_near(br->load_kg, 51717, 1.0);
    assert_near(br->crit_r, 35.1, 0.01);
    assert_near(br->crit_cap_kg, 58500, 0.5);
    assert_near(br->crit_pct, 88.4, 0.05);
    assert_int_equal(strncmp(br->task, "Critical lift at 88 %", 21), 0);
    assert_int_equal(br->moving, 0);
    assert_near(br->tol_m, 0.25, 1e-9);
    /* the ring: from above the set point, white where the ring runs, not at its centre */
    const target_def *tg = &R.scn->targets[0];
    R.scene->show_target = 0;
    gfx_camera cam = {.eye = v3(tg->position.x, tg->position.y - 1.0, tg->position.z + 4.0),
                      .fwd = gfx_v3norm(v3(0, 1.0, -4.0)),
                      .up = v3(0, 0, 1),
                      .fovy_rad = 0.5,
                      .znear = 0.1,
                      .zfar = 3000};
    hud_draw(R.batch, &hi);
    draw(&cam, R.batch, "briefing-s4");
    R.scene->show_target = -1;
    gfx_mat4 vp = gfx_camera_viewproj(&cam, (double)W / H);
    double zpad = tg->position.z - R.scn->bodies[tg->load].half.z + 0.04;
    int ring = 0, centre;
    for (int k = 0; k < 8; k++) {
        double a = 2 * 3.14159265358979 * (k + 0.5) / 8, x, y;
        vec3 p = v3(tg->position.x + tg->pos_tol_m * cos(a),
                    tg->position.y + tg->pos_tol_m * sin(a), zpad);
        assert_int_equal(gfx_project(&vp, p, W, H, &x, &y), 1);
        ring += count_in(is_white, x, y, 1) > 0;
    }
    double cx, cy;
    assert_int_equal(
        gfx_project(&vp, v3(tg->position.x + 0.12, tg->position.y + 0.05, zpad), W, H, &cx, &cy),
        1);
    centre = count_in(is_white, cx, cy, 1);
    printf("tolerance ring: white at %d of 8 points on it, %d of 9 pixels inside it\n", ring,
           centre);
    assert_int_ge(ring, 7);
    assert_int_equal(centre, 0);
    /* the panel: its dark backing under the LMI panel */
    int panel = 0;
    for (int y = 290; y < 330; y++)
        for (int x = 20; x < 300; x++) {
            const uint8_t *c = px(x, y);
            panel += c[0] < 40 && c[1] < 40 && c[2] < 45;
        }
    assert_int_ge(panel, 5000);
}

/* A camera 40 m south and 30 m up looking north, tilted by up (sky behind the HUD for
 * up > 0, the site for up < 0): the backdrop of the HUD pictures. */
static gfx_camera hud_camera(double up)
{
    return (gfx_camera){.eye = v3(0, -40, 30),
                        .fwd = gfx_v3norm(v3(0, 1, up)),
                        .up = v3(0, 0, 1),
                        .fovy_rad = 0.9,
                        .znear = 0.2,
                        .zfar = 3000};
}

/* Rows of message text: runs of rows in the messages' column with white glyph pixels. */
static int message_rows(void)
{
    int rows = 0, in = 0;
    for (int y = H - 1; y > 300; y--) {
        int white = 0;
        for (int x = 16; x < 400; x++)
            white += is_white(px(x, y));
        if (white > 0 && !in)
            rows++;
        in = white > 0;
    }
    return rows;
}

static void test_messages_collapse_repeats_and_show_the_newest_three(void **state)
{
    (void)state;
    load("s0-tower-lift.json");
    static hud_info hi;
    memset(&hi, 0, sizeof hi);
    hi.w = W;
    hi.h = H;
    hi.role = ROLE_OBSERVER;
    hi.crane = -1;
    hi.now = 100.0;
    const float white[3] = {1, 1, 1};
    for (int i = 0; i < 4; i++)
        hud_msg_add(&hi, 100.0, white, "TC1 at 91 % of chart: LMI warning");
    assert_int_equal(hi.n_msgs, 1);
    assert_int_equal(hi.msg_count[0], 4);
    char text[64];
    for (int i = 0; i < 70; i++) {
        snprintf(text, sizeof text, "message %d", i);
        hud_msg_add(&hi, 100.0, white, text);
    }
    assert_int_equal(hi.n_msgs, HUD_MAX_MSGS); /* the oldest dropped */
    assert_string_equal(hi.msg[HUD_MAX_MSGS - 1], "message 69");
    assert_string_equal(hi.msg[0], "message 6");
    gfx_camera cam = hud_camera(0.6); /* sky behind the text */
    hud_draw(R.batch, &hi);
    draw(&cam, R.batch, "messages-newest");
    int shown = message_rows();
    hi.log_open = 1;
    hud_draw(R.batch, &hi);
    draw(&cam, R.batch, "messages-log");
    int logged = message_rows();
    hi.log_open = 0;
    hi.now = 100.0 + HUD_MSG_LIFE_S + 0.5;
    hud_draw(R.batch, &hi);
    draw(&cam, R.batch, "messages-faded");
    int faded = message_rows();
    printf("messages: %d rows of text shown, %d with the log open, %d after %.0f s\n", shown,
           logged, faded, HUD_MSG_LIFE_S + 0.5);
    assert_int_equal(shown, 3);
    assert_int_gt(logged, 3);
    assert_int_equal(faded, 0);
}

static int is_yellow(const uint8_t *c)
{
    return c[0] > 180 && c[1] > 140 && c[2] < 90;
}

static void test_paused_is_drawn_for_an_operator(void **state)
{
    (void)state;
    load("s0-tower-lift.json");
    static hud_info hi;
    hud_for(&hi, 40, 0, 0, 0);
    gfx_camera cam = hud_camera(-0.4);
    int yellow[2];
    for (int paused = 0; paused < 2; paused++) {
        hi.paused = paused;
        hud_draw(R.batch, &hi);
        draw(&cam, R.batch, paused ? "operator-paused" : "operator-running");
        yellow[paused] = 0;
        for (int y = H / 2 - 50; y < H / 2 + 10; y++)
            for (int x = W / 2 - 150; x < W / 2 + 150; x++)
                yellow[paused] += is_yellow(px(x, y));
    }
    printf("PAUSED: %d yellow pixels in the middle paused, %d running\n", yellow[1], yellow[0]);
    assert_int_ge(yellow[1], 300);
    assert_int_le(yellow[0], 20);
}

static int red_label_pixels(void)
{
    float x, y, bw, bh;
    hud_capacity_bar_rect(W, H, &x, &y, &bw, &bh);
    int red = 0;
    for (int yy = (int)(y + bh + 6); yy < (int)(y + bh + 30); yy++)
        for (int xx = (int)(x + bw - 110); xx < (int)(x + bw); xx++) {
            const uint8_t *c = px(xx, yy);
            red += c[0] > 180 && c[1] < 90 && c[2] < 90;
        }
    return red;
}

static void test_the_bar_is_red_under_cut_out_and_its_text_readable(void **state)
{
    (void)state;
    load("s0-tower-lift.json");
    /* what the limiter can say with its braking margin and its hysteresis: a cut-out at
     * 98.5 %, a warning at 89.5 %, and the plain cases */
    static const struct {
        double pct;
        int warning, cutout;
    } cases[] = {{0, 0, 0},    {50, 0, 0},   {89.5, 1, 0}, {95, 1, 0},
                 {98.5, 1, 1}, {99.5, 1, 1}, {105, 1, 1},  {130, 1, 1}};
    gfx_camera cam = hud_camera(-0.4);
    float bx, by, bw, bh;
    hud_capacity_bar_rect(W, H, &bx, &by, &bw, &bh);
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        static hud_info hi;
        hud_for(&hi, cases[i].pct, cases[i].warning, cases[i].cutout, 0);
        hud_draw(R.batch, &hi);
        char name[64];
        snprintf(name, sizeof name, "lmi-%.1f-%d%d", cases[i].pct, cases[i].warning,
                 cases[i].cutout);
        draw(&cam, R.batch, name);
        const uint8_t *c = px((int)bx + 3, (int)(by + bh * 0.5f));
        int red_bar = c[0] > 170 && c[1] < 90 && c[2] < 90;
        int yellow_bar = is_yellow(c);
        int red_label = red_label_pixels();
        /* the percentage: white glyph pixels and dark outline pixels where it is written */
        int white = 0, dark = 0;
        for (int y = (int)by + 2; y < (int)(by + bh) - 2; y++)
            for (int x = (int)bx + 6; x < (int)bx + 80; x++) {
                const uint8_t *p = px(x, y);
                white += p[0] > 230 && p[1] > 230 && p[2] > 230;
                dark += p[0] < 40 && p[1] < 40 && p[2] < 40;
            }
        printf("%5.1f %% warning %d cut-out %d: bar pixel %u %u %u (red %d, yellow %d), %d red "
               "label pixels; text %d white, %d dark\n",
               cases[i].pct, cases[i].warning, cases[i].cutout, c[0], c[1], c[2], red_bar,
               yellow_bar, red_label, white, dark);
        if (cases[i].cutout) {
            assert_int_ge(red_label, 40);
            assert_int_equal(red_bar, 1); /* never yellow under a red label */
        } else {
            assert_int_le(red_label, 10);
            assert_int_equal(yellow_bar, cases[i].warning || cases[i].pct >= 90);
        }
        assert_int_ge(white, 30);
        assert_int_ge(dark, 30);
    }
    /* a failed limiter says so in white on its frame, not CUT-OUT in red */
    static hud_info hi;
    hud_for(&hi, 110.9, 1, 1, 1);
    hud_draw(R.batch, &hi);
    draw(&cam, R.batch, "lmi-failed");
    int red_label = red_label_pixels(), white = 0;
    for (int y = (int)(by + bh + 6); y < (int)(by + bh + 30); y++)
        for (int x = (int)(bx + bw - 130); x < (int)(bx + bw); x++) {
            const uint8_t *p = px(x, y);
            white += p[0] > 220 && p[1] > 220 && p[2] > 220;
        }
    printf("LMI FAILED at 110.9 %%: %d red label pixels, %d white\n", red_label, white);
    assert_int_le(red_label, 10);
    assert_int_ge(white, 40);
    assert_string_equal(hud_lmi_state_name(hi.lmi_state), "LMI FAILED");
}

/* Reads chart `id` of the crane definition file def (relative to the scenario folder) with
 * cJSON, apart from the scenario loader: rows of [radius m, capacity kg]. */
static int chart_from_json(const char *def, const char *id, double (*rows)[2], int max)
{
    char path[512];
    snprintf(path, sizeof path, "%s/scenarios/%s", CRANE_SOURCE_DIR, def);
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    static char text[1 << 16];
    size_t len = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[len] = '\0';
    cJSON *root = cJSON_ParseWithOpts(text, NULL, 0);
    assert_non_null(root);
    int n = -1;
    const cJSON *ch;
    cJSON_ArrayForEach(ch, cJSON_GetObjectItemCaseSensitive(root, "charts"))
    {
        const cJSON *cid = cJSON_GetObjectItemCaseSensitive(ch, "id");
        if (!cJSON_IsString(cid) || strcmp(cid->valuestring, id) != 0)
            continue;
        n = 0;
        const cJSON *row;
        cJSON_ArrayForEach(row, cJSON_GetObjectItemCaseSensitive(ch, "rows"))
        {
            if (n < max) {
                rows[n][0] = cJSON_GetArrayItem(row, 0)->valuedouble;
                rows[n][1] = cJSON_GetArrayItem(row, 1)->valuedouble;
            }
            n++;
        }
    }
    cJSON_Delete(root);
    return n;
}

/* The band behind the marked chart row: (0.10, 0.30, 0.60). */
static int is_band(const uint8_t *c)
{
    return abs(c[0] - 26) < 12 && abs(c[1] - 77) < 12 && abs(c[2] - 153) < 12;
}

/* The load chart panel on s4 (the LR 1600/2, both charts): for radii on a row, between rows
 * and past the last one, the row the panel marks is the row the chart code rates the radius
 * with (sim_chart_capacity), and its text is that row as the crane definition's JSON lists
 * it (read here with cJSON): the next longer radius of the chart in use. The band is drawn
 * on the marked line. */
static void test_the_load_chart_panel_marks_the_row_the_chart_rates_the_radius_with(void **state)
{
    (void)state;
    load("s4-lr1600-capacity.json");
    static crane_def cd; /* a copy whose chart is set to each of the two */
    cd = R.scn->cranes[0];
    assert_int_equal(cd.n_charts, 2);
    static const double radii[] = {12.0, 13.0, 20.5, 35.1, 36.0, 36.01, 67.5, 71.9};
    gfx_camera cam = hud_camera(0.6); /* sky behind the panel */
    for (int chart = 0; chart < 2; chart++) {
        double js[64][2];
        int nj = chart_from_json("../data/cranes/lr1600.json", cd.charts[chart].id, js, 64);
        assert_int_equal(nj, cd.charts[chart].rows);
        cd.chart = chart;
        for (size_t k = 0; k < sizeof radii / sizeof radii[0]; k++) {
            static hud_info hi;
            hud_for(&hi, 50, 0, 0, 0);
            hi.has_slew = 1;
            hi.radius_m = radii[k];
            hi.chartp.open = 1;
            hi.chartp.chart = chart;
            snprintf(hi.chartp.hook_over, sizeof hi.chartp.hook_over, "ground");
            char rows[HUD_CHART_ROWS][48];
            int first, marked;
            int n = hud_chart_lines(&hi, rows, HUD_CHART_ROWS, &first, &marked);
            double cap = sim_chart_capacity(&cd, radii[k]); /* the chart code */
            int jr = -1;                                    /* the JSON's next longer row */
            for (int i = nj - 1; i >= 0; i--)
                if (js[i][0] >= radii[k])
                    jr = i;
            double r_drawn = -1, t_drawn = -1;
            if (marked >= 0)
                assert_int_equal(sscanf(rows[marked], "%lf m %lf t", &r_drawn, &t_drawn), 2);
            printf("%-9s r %6.2f m: chart code %8.0f kg; JSON row %d%s; panel marks '%s' "
                   "(line %d of %d, chart row %d)\n",
                   cd.charts[chart].id, radii[k], cap, jr, jr >= 0 ? "" : " (beyond the chart)",
                   marked >= 0 ? rows[marked] : "-", marked, n, first + marked);
            assert_int_gt(n, 0);
            if (jr < 0) { /* beyond the last row: rated 0, nothing marked */
                assert_near(cap, 0, 1e-9);
                assert_int_equal(marked, -1);
                continue;
            }
            assert_near(cap, js[jr][1], 1e-6);
            assert_int_ge(marked, 0);
            assert_int_equal(first + marked, jr);
            assert_near(r_drawn, js[jr][0], 0.05);
            assert_near(t_drawn * 1000.0, cap, 5.0);
            if (k != 3)
                continue;
            /* the picture: the band lies on the marked line and on no other */
            hud_draw(R.batch, &hi);
            draw(&cam, R.batch, chart ? "chart-panel-superlift" : "chart-panel-main");
            float px0, py0, pw, ph, y0;
            hud_chart_rect(&hi, &px0, &py0, &pw, &ph, &y0);
            int on = 0, off = 0;
            for (int line = 0; line < n; line++) {
                int yy = (int)(y0 + (float)line * HUD_CHART_ROW_H - 5);
                int band = 0;
                for (int x = (int)px0 + 12; x < (int)(px0 + pw) - 12; x++)
                    band += is_band(px(x, yy));
                if (line == marked)
                    on = band;
                else
                    off = band > off ? band : off;
            }
            printf("  band: %d pixels on the marked line, at most %d on another\n", on, off);
            assert_int_ge(on, 150);
            assert_int_le(off, 10);
        }
    }
}

static int obstacle_index(const char *id)
{
    for (int o = 0; o < R.scn->n_obstacles; o++)
        if (strcmp(R.scn->obstacles[o].id, id) == 0)
            return o;
    print_error("no obstacle %s\n", id);
    fail();
    return -1;
}

/* Mean brightness (r + g + b) of the 5 x 5 pixels round (x, y). */
static double brightness(double x, double y)
{
    double sum = 0;
    for (int dy = -2; dy <= 2; dy++)
        for (int dx = -2; dx <= 2; dx++) {
            const uint8_t *c = px((int)lround(x) + dx, (int)lround(y) + dy);
            sum += c[0] + c[1] + c[2];
        }
    return sum / 25.0;
}

/* The brightness at the picture of spot from cam (looking at it, up given) with the first
 * load at p and with it 400 m away: lit[1] and lit[0]; the pictures are name-load and
 * name-none. */
static void shadow_lit(const char *name, gfx_camera *cam, vec3 spot, vec3 p, double lit[2])
{
    cam->fovy_rad = 0.8;
    cam->znear = 0.2;
    cam->zfar = 3000;
    cam->fwd = gfx_v3norm(gfx_v3sub(spot, cam->eye));
    gfx_mat4 vp = gfx_camera_viewproj(cam, (double)W / H);
    double sx, sy;
    assert_int_equal(gfx_project(&vp, spot, W, H, &sx, &sy), 1);
    int b = gfx_scene_first_load(R.scn);
    for (int with = 0; with < 2; with++) {
        R.view->x[b] = with ? p : v3(p.x + 400, p.y, p.z);
        char png[64];
        snprintf(png, sizeof png, "shadow-%s-%s", name, with ? "load" : "none");
        draw(cam, NULL, png);
        lit[with] = brightness(sx, sy);
    }
}

/* Shadows fall on the tops of things, not only on the ground: the bundle of s0 held 4 m
 * above the roof of the existing building, the truck bed and the pad. Where its centre's
 * shadow falls on that top (the point p - d h / d_z along the sun's direction d, worked out
 * here: a plane and a ray), seen from above and from the side away from the load, the top
 * is darker than the same pixel with the load taken away: at most 0.75 of it (the planar
 * shadow's alpha of 0.475 leaves about 0.53). */
static void test_shadows_fall_on_roofs_pads_and_truck_beds(void **state)
{
    (void)state;
    static const char *const tops[] = {"existing_building", "truck_bed", "pad"};
    vec3 d = gfx_sun_dir(); /* the sun's direction is the scene's choice; the rest is ours */
    for (size_t k = 0; k < sizeof tops / sizeof tops[0]; k++) {
        load("s0-tower-lift.json");
        const obstacle_def *o = &R.scn->obstacles[obstacle_index(tops[k])];
        double top = o->center.z + o->half.z;
        int b = gfx_scene_first_load(R.scn);
        /* the load 4 m above the top, placed so its shadow's centre falls on the middle */
        double h = 4.0 + R.scn->bodies[b].half.z;
        vec3 shadow = v3(o->center.x, o->center.y, top);
        vec3 p = v3(shadow.x + d.x * h / d.z, shadow.y + d.y * h / d.z, top + h);
        gfx_camera cam = {.eye = v3(shadow.x - 6 * d.x, shadow.y - 6 * d.y, top + 18),
                          .up = v3(0, 1, 0)};
        double lit[2];
        shadow_lit(tops[k], &cam, shadow, p, lit);
        printf("shadow on %s (top at %.2f m): the load at %.1f %.1f %.1f, its shadow's centre "
               "at %.1f %.1f: brightness %.0f with the load, %.0f without (%.2f)\n",
               tops[k], top, p.x, p.y, p.z, shadow.x, shadow.y, lit[1], lit[0], lit[1] / lit[0]);
        assert_gt(lit[0], 60); /* the top itself is in the picture, lit */
        assert_lt(lit[1], 0.75 * lit[0]);
    }
}

/* The load's shadow on a face of something (centre c, outward normal n, horizontal, facing
 * the sun): the load placed on the ray from c towards the sun, 2 m out from the face plus
 * its own half diagonal, and a camera 14 m out in front of the face at c's height, looking
 * at c. The pixel at c is darker with the load there than with it 400 m away (at most 0.75
 * of it, as on the tops). */
static void check_shadow_on_face(const char *what, vec3 c, vec3 n)
{
    vec3 d = gfx_sun_dir();
    double nd = gfx_v3dot(n, d);
    assert_gt(nd, 0.05); /* the face looks towards the sun */
    int b = gfx_scene_first_load(R.scn);
    vec3 hb = R.scn->bodies[b].half;
    double out = 2.0 + sqrt(hb.x * hb.x + hb.y * hb.y + hb.z * hb.z);
    vec3 p = gfx_v3add(c, gfx_v3scale(d, out / nd));
    gfx_camera cam = {.eye = gfx_v3add(c, gfx_v3scale(n, 14.0)), .up = v3(0, 0, 1)};
    double lit[2];
    shadow_lit(what, &cam, c, p, lit);
    printf("shadow on %s: the face's centre %.2f %.2f %.2f (normal %.2f %.2f %.2f), the load at "
           "%.1f %.1f %.1f: brightness %.0f with the load, %.0f without (%.2f)\n",
           what, c.x, c.y, c.z, n.x, n.y, n.z, p.x, p.y, p.z, lit[1], lit[0], lit[1] / lit[0]);
    assert_gt(lit[0], 60); /* the face itself is in the picture, lit */
    assert_lt(lit[1], 0.75 * lit[0]);
}

/* Of a box turned by r9 (row-major; NULL: not turned) with half sizes h round c: the side
 * (a horizontal normal) that faces the sun most, its centre and normal. */
static void sunlit_side(const double *r9, vec3 c, vec3 h, vec3 *fc, vec3 *fn)
{
    static const double ident[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    const double *r = r9 ? r9 : ident;
    double hs[3] = {h.x, h.y, h.z}, best = -2;
    vec3 d = gfx_sun_dir();
    for (int ax = 0; ax < 3; ax++)
        for (int sgn = -1; sgn <= 1; sgn += 2) {
            vec3 n = v3(sgn * r[0 * 3 + ax], sgn * r[1 * 3 + ax], sgn * r[2 * 3 + ax]);
            if (fabs(n.z) > 0.1 || gfx_v3dot(n, d) <= best)
                continue;
            best = gfx_v3dot(n, d);
            *fn = n;
            *fc = gfx_v3add(c, gfx_v3scale(n, hs[ax]));
        }
}

/* The load's shadow falls on the sides of boxes and on the cranes too: on the sunlit side
 * of s0's existing building, and on the sunlit side of its tower crane's mast (5 m below
 * the mast's top, where nothing else stands). */
static void test_shadows_fall_on_box_sides_and_on_the_crane(void **state)
{
    (void)state;
    load("s0-tower-lift.json");
    const obstacle_def *o = &R.scn->obstacles[obstacle_index("existing_building")];
    double yr[9] = {cos(o->yaw), -sin(o->yaw), 0, sin(o->yaw), cos(o->yaw), 0, 0, 0, 1};
    vec3 c, n;
    sunlit_side(yr, o->center, o->half, &c, &n);
    check_shadow_on_face("building-side", c, n);

    load("s0-tower-lift.json");
    const crane_def *cd = &R.scn->cranes[0];
    const part_def *mast = NULL;
    for (int i = 0; i < cd->n_parts && !mast; i++)
        if (strstr(cd->parts[i].id, "mast"))
            mast = &cd->parts[i];
    assert_non_null(mast);
    int k = mast->frame < -1 ? -1 : mast->frame >= cd->n_axes ? cd->n_axes - 1 : mast->frame;
    xform f = sim_kin_frame_at(R.scn, 0, R.view->q[0], 0.0, k);
    vec3 centre = gfx_xapply(&f, mast->center);
    sunlit_side(f.r, centre, mast->half, &c, &n);
    /* the mast's top is its centre's height plus its half height along its (vertical) axis */
    double top = centre.z + fabs(f.r[2 * 3 + 0]) * mast->half.x +
                 fabs(f.r[2 * 3 + 1]) * mast->half.y + fabs(f.r[2 * 3 + 2]) * mast->half.z;
    c.z = top - 5.0;
    check_shadow_on_face("crane-mast", c, n);
}

/* Ropes stay continuous at a distance: s0's hoist rope seen from 300 m against the sky,
 * where its 6 cm are about a fifth of a pixel. Along the rope's projection (from a quarter
 * to nine tenths of its length, clear of the truck), a pixel within one of each of 60
 * points is darker than 0.8 of the sky 10 pixels to its side: at least 57 of the 60 (a line
 * that breaks into dashes finds the rope at a fraction of them). */
static void test_ropes_stay_continuous_at_a_distance(void **state)
{
    (void)state;
    load("s0-tower-lift.json");
    int r = -1;
    for (int i = 0; i < R.scn->n_ropes && r < 0; i++)
        if (R.scn->ropes[i].kind == ROPE_HOIST && R.scn->ropes[i].top.kind == END_TIP &&
            R.scn->ropes[i].bottom.kind == END_BODY)
            r = i;
    assert_int_ge(r, 0);
    const rope_def *rd = &R.scn->ropes[r];
    vec3 a = cl_view_tip(R.scn, R.view, rd->top.a, rd->top.b, 0.0), b = R.view->x[rd->bottom.a];
    vec3 mid = gfx_v3scale(gfx_v3add(a, b), 0.5);
    gfx_camera cam = {.eye = v3(mid.x, mid.y - 300, 2.0),
                      .up = v3(0, 0, 1),
                      .fovy_rad = 0.6,
                      .znear = 0.2,
                      .zfar = 3000};
    cam.fwd = gfx_v3norm(gfx_v3sub(mid, cam.eye));
    draw(&cam, NULL, "rope-at-300m");
    gfx_mat4 vp = gfx_camera_viewproj(&cam, (double)W / H);
    int found = 0, n = 60;
    for (int k = 0; k < n; k++) {
        double u = 0.1 + 0.65 * k / (n - 1.0); /* from the hook end (b) up */
        vec3 p = gfx_v3add(b, gfx_v3scale(gfx_v3sub(a, b), u));
        double x, y;
        assert_int_equal(gfx_project(&vp, p, W, H, &x, &y), 1);
        const uint8_t *sky = px((int)lround(x) + 10, (int)lround(y));
        double ref = sky[0] + sky[1] + sky[2], dark = 1e9;
        for (int dy = -1; dy <= 1; dy++)
            for (int dx = -1; dx <= 1; dx++) {
                const uint8_t *c = px((int)lround(x) + dx, (int)lround(y) + dy);
                dark = fmin(dark, c[0] + c[1] + c[2]);
            }
        found += dark < 0.8 * ref;
    }
    double m_per_px = 2 * tan(0.3) / H * gfx_v3len(gfx_v3sub(mid, cam.eye));
    printf("hoist rope from %.0f m (%.2f m a pixel, the rope %.2f m): found at %d of %d points "
           "along it\n",
           gfx_v3len(gfx_v3sub(mid, cam.eye)), m_per_px, 0.06, found, n);
    assert_int_ge(found, 57);
}

/* The instance whose box is centred at c (the first one), or -1. */
static int inst_at(vec3 c)
{
    for (int i = 0; i < R.scene->n; i++) {
        const float *m = R.scene->inst[i].model;
        if (fabs(m[12] - c.x) < 1e-3 && fabs(m[13] - c.y) < 1e-3 && fabs(m[14] - c.z) < 1e-3)
            return i;
    }
    return -1;
}

static void test_the_hook_block_is_drawn_with_its_own_yaw(void **state)
{
    (void)state;
    load("s4-lr1600-capacity.json");
    int h = -1;
    for (int b = 0; b < R.scn->n_bodies; b++)
        if (R.scn->bodies[b].kind == BODY_HOOK && R.scn->bodies[b].rotator_axis >= 0)
            h = b;
    assert_int_ge(h, 0);
    /* The rotator's axis at 0 and the block, which lags it, at 90 degrees. */
    R.view->q[R.scn->bodies[h].crane][R.scn->bodies[h].rotator_axis] = 0.0;
    const double pi = 3.14159265358979323846;
    quat q = {cos(pi / 4), 0, 0, sin(pi / 4)};
    R.view->q_body[h] = q;
    gfx_scene_update(R.scene, R.scn, R.view, 0.0);
    int i = inst_at(R.view->x[h]);
    assert_int_ge(i, 0);
    const float *m = R.scene->inst[i].model;
    double rad = R.scn->bodies[h].half.x;
    printf("hook block at 90 deg, rotator at 0: its box's x axis (%.3f, %.3f), 0.7 r = %.3f\n",
           m[0], m[1], 0.7 * rad);
    assert_near(m[0], 0.0, 1e-4);
    assert_near(m[1], 0.7 * rad, 1e-4);
}

static void test_the_vessel_is_drawn_where_the_deck_has_heaved_it(void **state)
{
    (void)state;
    load("s3-offshore-transfer.json");
    int o = -1;
    for (int i = 0; i < R.scn->n_obstacles; i++)
        if (strcmp(R.scn->obstacles[i].id, "hull") == 0)
            o = i;
    assert_int_ge(o, 0);
    assert_int_equal(R.scn->obstacles[o].on_deck, 1);
    /* A quarter period into the 1 m / 10 s heave the deck is 1 m up (A sin(pi / 2)). */
    double t = 2.5;
    vec3 c = R.scn->obstacles[o].center, up = c;
    up.z += 1.0 * sin(2 * 3.14159265358979323846 * t / 10.0);
    gfx_scene_update(R.scene, R.scn, R.view, t);
    int moved = inst_at(up), still = inst_at(c);
    printf("hull at t = %.1f s: drawn at z = %.3f (instance %d), at the level deck's %.3f: %d\n", t,
           up.z, moved, c.z, still);
    assert_int_ge(moved, R.scene->n_static);
    assert_int_equal(still, -1);
}

/* s5's target on the vessel's deck heaves with it: at t = 2.5 s (a quarter of the 10 s
 * period) the pad and the tolerance marks (whose heading lines meet at the target's centre)
 * are 1 m above where they are given with the deck level, at 7.5 s 1 m below; and drawn from
 * the `deck` signal vantage point at 2.5 s, the pad's green is where its raised centre
 * projects (at the level deck's place it would lie inside the raised deck). */
static void test_the_s5_deck_target_moves_with_the_heaving_deck(void **state)
{
    (void)state;
    load("s5-knuckle-heave.json");
    assert_int_equal(R.scn->n_targets, 1);
    const target_def *tg = &R.scn->targets[0];
    assert_int_equal(tg->on_deck, 1);
    /* the reference motion: heave only, 1 m over 10 s (the scenario file's deck) */
    assert_near(R.scn->deck.heave_amp_m, 1.0, 0.0);
    assert_near(R.scn->deck.heave_period_s, 10.0, 0.0);
    assert_near(R.scn->deck.roll_amp_rad, 0.0, 0.0);
    assert_near(R.scn->deck.pitch_amp_rad, 0.0, 0.0);
    vec3 h = R.scn->bodies[tg->load].half;
    vec3 pad = v3(tg->position.x, tg->position.y, tg->position.z - h.z + 0.012);
    vec3 mark = v3(tg->position.x, tg->position.y, tg->position.z - h.z + 0.04);
    R.scene->show_target = 0;
    const double ts[3] = {0.0, 2.5, 7.5};
    for (int k = 0; k < 3; k++) {
        double dz = 1.0 * sin(2 * 3.14159265358979323846 * ts[k] / 10.0);
        gfx_scene_update(R.scene, R.scn, R.view, ts[k]);
        vec3 p = pad, m = mark;
        p.z += dz;
        m.z += dz;
        int at_pad = inst_at(p), at_mark = inst_at(m);
        int level_pad = k ? inst_at(pad) : -1, level_mark = k ? inst_at(mark) : -1;
        printf("deck target at t = %.1f s (deck %+.3f m): pad at z = %.3f instance %d, marks at "
               "z = %.3f instance %d; at the level deck's place: %d, %d\n",
               ts[k], dz, p.z, at_pad, m.z, at_mark, level_pad, level_mark);
        assert_int_ge(at_pad, R.scene->n_static); /* drawn with the moving part */
        assert_int_ge(at_mark, R.scene->n_static);
        assert_int_equal(level_pad, -1);
        assert_int_equal(level_mark, -1);
    }
    R.scene->show_target = -1;
    /* the briefing's distance and height to the target: none for the basket set on the
     * raised spot (1 m above where the target is given), 1 m for it at the given place */
    static hud_briefing br;
    int bk = tg->load;
    vec3 was = R.view->x[bk];
    R.view->x[bk] = v3(tg->position.x, tg->position.y, tg->position.z + 1.0);
    hud_briefing_fill(&br, R.scn, R.view, 0, 2.5);
    printf("the basket on the raised spot at t = 2.5 s: the briefing says %.3f m off, %+.3f m "
           "in height\n",
           br.dist_m, br.dz_m);
    assert_int_equal(br.has_target, 1);
    assert_near(br.dist_m, 0.0, 1e-9);
    assert_near(br.dz_m, 0.0, 1e-9);
    R.view->x[bk] = tg->position;
    hud_briefing_fill(&br, R.scn, R.view, 0, 2.5);
    assert_near(br.dz_m, -1.0, 1e-9);
    R.view->x[bk] = was;
    /* from the deck's vantage point at 2.5 s */
    static gfx_camlist cl;
    gfx_camlist_init(&cl, R.scn);
    double t = 2.5;
    gfx_camera cam = gfx_cam_compute(&cl.cam[camera_index(&cl, "deck")], R.scn, R.view, t);
    gfx_scene_update(R.scene, R.scn, R.view, t);
    gfx_renderer_draw(R.ren, R.scene, &cam, W, H, NULL, W, H);
    read_and_save("deck-target-heaved");
    gfx_mat4 vp = gfx_camera_viewproj(&cam, (double)W / H);
    double x, y;
    vec3 up = v3(pad.x, pad.y, pad.z + 1.0 + 0.012); /* the raised pad's top */
    int in = gfx_project(&vp, up, W, H, &x, &y);
    int green = in ? count_in(is_target, x, y, 3) : 0;
    printf("from the deck vantage point at t = %.1f s the raised pad projects to (%.0f, %.0f): "
           "%d of 49 pixels the pad's green\n",
           t, x, y, green);
    assert_int_equal(in, 1);
    assert_int_ge(green, 25);
}

/* The signal person's vest (0.70, 0.95, 0.10), lit or in shade. */
static int is_vest(const uint8_t *c)
{
    return c[1] > 90 && c[0] > 0.55 * c[1] && c[0] < 0.9 * c[1] && c[2] < 0.4 * c[1];
}

/* Projected height (pixels of a picture h high) of the figure of vantage point v from cam. */
static double figure_px(const gfx_camera *cam, int v, int w, int h)
{
    const vantage_def *vp = &R.scn->vantages[v];
    double feet = vp->position.z - GFX_FIGURE_EYE;
    gfx_mat4 m = gfx_camera_viewproj(cam, (double)w / h);
    double x0, y0, x1, y1;
    int in0 = gfx_project(&m, v3(vp->position.x, vp->position.y, feet), w, h, &x0, &y0);
    int in1 =
        gfx_project(&m, v3(vp->position.x, vp->position.y, feet + GFX_FIGURE_TOP), w, h, &x1, &y1);
    return in0 && in1 ? hypot(x1 - x0, y1 - y0) : 0;
}

/* From the cab, a signal person's arm pose must read. N = 80 pixels for the whole figure:
 * its arm (two 0.32 m segments of a 1.85 m figure) then spans about 28 pixels and its 9 cm
 * section 4, enough to tell an arm up, level or down and a bent elbow. Looked at from the
 * cab with the cab's field of view the figures of s0 and s4 are far smaller (printed), and
 * a tower crane's cab sees them from high above, foreshortened to a hard hat, so the
 * operator gets the inset (gfx_camera_signal). Every
 * signal vantage point of s0 and s4, the figure in HOIST's pose: its projected height in
 * the inset at least N, and its vest's colour there (not hidden behind the site). */
static void check_signal_inset(const char *file)
{
    load(file);
    static gfx_camlist cl;
    gfx_camlist_init(&cl, R.scn);
    gfx_camera cab = gfx_cam_compute(&cl.cam[camera_index(&cl, "cab")], R.scn, R.view, 0.0);
    R.scene->signal = SIG_HOIST;
    for (int v = 0; v < R.scn->n_vantages; v++) {
        if (strncmp(R.scn->vantages[v].role, "signal", 6) != 0)
            continue;
        assert_int_equal(gfx_signal_vantage(R.scn, R.scn->vantages[v].id), v);
        int x, y, w, h;
        gfx_signal_inset_rect(W, H, 0, &x, &y, &w, &h);
        gfx_camera sc = gfx_camera_signal(R.scn, v, cab.eye);
        gfx_scene_update(R.scene, R.scn, R.view, 0.0);
        gfx_renderer_draw(R.ren, R.scene, &cab, W, H, NULL, W, H);
        gfx_renderer_draw_inset(R.ren, R.scene, &sc, x, y, w, h, W, H);
        char name[64];
        snprintf(name, sizeof name, "signal-inset-%.2s-%s", file, R.scn->vantages[v].id);
        read_and_save(name);
        /* the cab's eye and field of view turned to look straight at the figure */
        gfx_camera look = cab;
        const vantage_def *vd = &R.scn->vantages[v];
        look.fwd = gfx_v3norm(gfx_v3sub(
            v3(vd->position.x, vd->position.y, vd->position.z - GFX_FIGURE_EYE + 0.9), cab.eye));
        look.up = v3(0, 0, 1);
        double in_cab = figure_px(&look, v, W, H), in_inset = figure_px(&sc, v, w, h);
        int vest = 0;
        for (int yy = y; yy < y + h; yy++)
            for (int xx = x; xx < x + w; xx++)
                vest += is_vest(px(xx, yy));
        printf("%s %s: the figure %.1f m from the cab is %.0f px tall looking at it from the cab "
               "(%.0f deg field of view, %d px high), %.0f px "
               "in the %dx%d inset (fov %.1f deg), %d vest pixels there\n",
               file, vd->id, gfx_v3len(gfx_v3sub(vd->position, cab.eye)), in_cab,
               cab.fovy_rad * 57.29577951308232, H, in_inset, w, h, sc.fovy_rad * 57.29577951308232,
               vest);
        assert_int_ge((int)in_inset, 80);
        assert_int_ge(vest, 150);
    }
    R.scene->signal = -1;
}

static void test_the_signal_persons_figure_reads_from_the_cabs_of_s0_and_s4(void **state)
{
    (void)state;
    check_signal_inset("s0-tower-lift.json");
    check_signal_inset("s4-lr1600-capacity.json");
}

/* Share of the pixels of rectangle x, y, w, h that are the panels' dark backing. */
static double panel_share(float x, float y, float w, float h)
{
    int dark = 0, n = 0;
    for (int yy = (int)y + 2; yy < (int)(y + h) - 2; yy += 2)
        for (int xx = (int)x + 2; xx < (int)(x + w) - 2; xx += 2, n++) {
            const uint8_t *c = px(xx, yy);
            dark += c[0] < 40 && c[1] < 40 && c[2] < 45;
        }
    return n ? (double)dark / n : 0;
}

/* The instructor moves the LMI panel off the pick-up area: M puts it top right, then bottom
 * left, then back; a drag's offset keeps at least 40 pixels of it in the window. The panel's
 * dark backing is where hud_lmi_panel_rect says and gone from where it was. */
static void test_the_instructor_moves_the_lmi_panel(void **state)
{
    (void)state;
    load("s4-lr1600-capacity.json");
    static hud_info hi;
    hud_for(&hi, 60, 0, 0, 0);
    hi.role = ROLE_INSTRUCTOR;
    gfx_camera cam = hud_camera(0.6);
    float x0, y0, w0, h0;
    hud_lmi_panel_rect(&hi, &x0, &y0, &w0, &h0);
    static const char *const names[3] = {"panel-top-right", "panel-bottom-left", "panel-home"};
    for (int k = 0; k < 3; k++) {
        hud_lmi_panel_next(W, H, &hi.panel_dx, &hi.panel_dy);
        float x, y, w, h;
        hud_lmi_panel_rect(&hi, &x, &y, &w, &h);
        hud_draw(R.batch, &hi);
        draw(&cam, R.batch, names[k]);
        double there = panel_share(x, y, w, h), home = panel_share(x0, y0, w0, h0);
        printf("M %d: the panel at %.0f, %.0f (%.0f x %.0f): %.0f %% of it dark; at its home "
               "place %.0f %%\n",
               k + 1, x, y, w, h, 100 * there, 100 * home);
        assert_gt(there, 0.7); /* the rest is its text and bar */
        assert_in_range((long)x, 0, W - (long)w);
        assert_in_range((long)y, 0, H - (long)h);
        if (k == 0)
            assert_lt(home, 0.2);
        else if (k == 1) /* in a 540 px window the bottom place overlaps the top one */
            assert_gt(y, y0 + 0.5 * h0);
        else
            assert_near(x, x0, 1e-6);
    }
    hi.panel_dx = -5000;
    hi.panel_dy = 5000;
    hud_lmi_panel_clamp(W, H, &hi.panel_dx, &hi.panel_dy);
    float x, y, w, h;
    hud_lmi_panel_rect(&hi, &x, &y, &w, &h);
    printf("dragged far off: the panel at %.0f, %.0f\n", x, y);
    assert_near(x + w, 40, 1e-3);
    assert_near(y, H - 40, 1e-3);
}

/* The F1 help of the instructor (the longest: 50 lines) fits a 960 x 540 window: the help's
 * text, in two columns, all inside the picture (white glyph rows from top to bottom stay
 * off the window's first and last 4 rows). */
static void test_the_instructors_help_fits_the_window(void **state)
{
    (void)state;
    load("s0-tower-lift.json");
    static hud_info hi;
    hud_for(&hi, 40, 0, 0, 0);
    hi.role = ROLE_INSTRUCTOR;
    static input_map m;
    char err[256];
    input_map_build(&m, R.scn, 0, NULL, err, sizeof err);
    static char help[8192];
    input_help_build(help, sizeof help, ROLE_INSTRUCTOR, &m);
    hi.help_text = help;
    hi.help = 1;
    gfx_camera cam = hud_camera(0.6);
    hud_draw(R.batch, &hi);
    draw(&cam, R.batch, "help-instructor");
    int first = -1, last = -1, lines = 1;
    for (const char *p = help; *p; p++)
        lines += *p == '\n';
    for (int y = 0; y < H; y++)
        for (int x = W / 2 - 300; x < W / 2 + 300; x++)
            if (is_white(px(x, y))) {
                if (first < 0)
                    first = y;
                last = y;
            }
    printf("instructor help: %d lines, text from row %d to %d of %d\n", lines, first, last, H);
    assert_int_ge(lines, 45);
    assert_int_ge(first, 4);
    assert_int_le(last, H - 5);
}

/* 1 when the rectangles (x, y, w, h) share a pixel. */
static int boxes_meet(const float a[4], const float b[4])
{
    return a[0] < b[0] + b[2] && b[0] < a[0] + a[2] && a[1] < b[1] + b[3] && b[1] < a[1] + a[3];
}

/* The layout's boxes for a w x h window: the banner, the two lines under it (their dark
 * strips: 14 px over the baseline, 5 under), the hook camera's label strip. */
static void banner_boxes(int w, int h, float box[4][4])
{
    hud_signal_banner_rect(w, h, &box[0][0], &box[0][1], &box[0][2], &box[0][3]);
    for (int i = 0; i < 2; i++) {
        box[1 + i][0] = box[0][0];
        box[1 + i][1] = hud_banner_line_y(w, h, i) - 14;
        box[1 + i][2] = box[0][2];
        box[1 + i][3] = 19;
    }
    int x, y, iw, ih;
    gfx_hook_inset_rect(w, h, &x, &y, &iw, &ih);
    hud_hook_label_rect(x, y, iw, ih, &box[3][0], &box[3][1], &box[3][2], &box[3][3]);
}

static int is_stop_red(const uint8_t *c) /* a STOP banner */
{
    return c[0] > 170 && c[1] < 60 && c[2] < 60;
}

static int is_frame(const uint8_t *c) /* the insets' opaque frame: near black */
{
    return c[0] < 40 && c[1] < 40 && c[2] < 45;
}

static int is_label_grey(const uint8_t *c) /* the label's letters */
{
    return c[0] > 120 && c[1] > 120 && c[2] > 120 && abs(c[0] - c[2]) < 40;
}

/* A small window's picture: the HUD of hi (and with hook_picture, the hook camera's
 * inset) drawn in the lower left of the test's window (GL's rows count up), read into img
 * (top row first, SMALL_W x SMALL_H) and saved as images/name.png. */
enum { SMALL_W = 640, SMALL_H = 480 };
static void draw_small(const hud_info *hi, int hook_picture, const char *name, uint8_t *img)
{
    hud_draw(R.batch, hi);
    gfx_camera cam = hud_camera(0.6);
    gfx_scene_update(R.scene, R.scn, R.view, 0.0);
    gfx_renderer_draw(R.ren, R.scene, &cam, SMALL_W, SMALL_H, R.batch, SMALL_W, SMALL_H);
    if (hook_picture) {
        gfx_camera hc = gfx_camera_hook(R.scn, 0, R.view, 0.0);
        gfx_renderer_draw_inset(R.ren, R.scene, &hc, hi->inset[0], hi->inset[1], hi->inset[2],
                                hi->inset[3], SMALL_W, SMALL_H);
    }
    static uint8_t up[SMALL_W * SMALL_H * 3];
    gfx_renderer_read(R.ren, SMALL_W, SMALL_H, up);
    for (int y = 0; y < SMALL_H; y++)
        memcpy(img + (size_t)y * SMALL_W * 3, up + (size_t)(SMALL_H - 1 - y) * SMALL_W * 3,
               (size_t)SMALL_W * 3);
    char png[512];
    snprintf(png, sizeof png, "%s/%s.png", IMG_DIR, name);
    gfx_png_write(png, img, SMALL_W, SMALL_H, 0);
    win_swap(R.win);
}

/* Pixels of a small window's picture inside box {x, y, w, h} for which pred holds. */
static int count_box(const uint8_t *img, const float box[4], int (*pred)(const uint8_t *))
{
    int k = 0;
    for (int y = (int)box[1]; y < (int)(box[1] + box[3]); y++)
        for (int x = (int)box[0]; x < (int)(box[0] + box[2]); x++)
            k += pred(img + ((size_t)y * SMALL_W + (size_t)x) * 3);
    return k;
}

static int is_any(const uint8_t *c)
{
    (void)c;
    return 1;
}

static void test_the_hook_cameras_label_keeps_clear_of_the_banner_at_640_px(void **state)
{
    (void)state;
    /* the boxes from the layout functions, every width from 640 px (the window's height
     * does not move them; 480 is the smallest the test draws) */
    for (int w = 640; w <= 3840; w++) {
        float box[4][4];
        banner_boxes(w, 480, box);
        for (int i = 0; i < 3; i++)
            if (boxes_meet(box[i], box[3]))
                fail_msg("at %d px the hook camera's label (%.0f, %.0f, %.0f x %.0f) meets box %d "
                         "(%.0f, %.0f, %.0f x %.0f)",
                         w, box[3][0], box[3][1], box[3][2], box[3][3], i, box[i][0], box[i][1],
                         box[i][2], box[i][3]);
    }
    /* drawn at 640x480 with a STOP on the operator's banner, the horn and the hook camera on */
    load("s0-tower-lift.json");
    static hud_info hi;
    hud_for(&hi, 40, 0, 0, 0);
    hi.w = SMALL_W;
    hi.h = SMALL_H;
    snprintf(hi.signal, sizeof hi.signal, "STOP");
    snprintf(hi.signal_who, sizeof hi.signal_who, "from ground");
    snprintf(hi.horn, sizeof hi.horn, "HORN TC1");
    gfx_hook_inset_rect(SMALL_W, SMALL_H, &hi.inset[0], &hi.inset[1], &hi.inset[2], &hi.inset[3]);
    static uint8_t img[SMALL_W * SMALL_H * 3];
    draw_small(&hi, 1, "hook-label-640", img);
    float box[4][4];
    banner_boxes(SMALL_W, SMALL_H, box);
    int red[4] = {0}, frame[4] = {0}, grey[4] = {0}, n[4] = {0};
    for (int i = 0; i < 4; i += 3) { /* the banner and the label strip */
        red[i] = count_box(img, box[i], is_stop_red);
        frame[i] = count_box(img, box[i], is_frame);
        grey[i] = count_box(img, box[i], is_label_grey);
        n[i] = count_box(img, box[i], is_any);
    }
    printf("640x480: banner %d of %d px red, %d frame; label strip %d of %d px frame, %d grey, "
           "%d red\n",
           red[0], n[0], frame[0], frame[3], n[3], grey[3], red[3]);
    assert_int_gt(red[0], n[0] * 3 / 4); /* the banner: red but for its lettering */
    assert_int_equal(frame[0], 0);       /* nothing of the frame over it */
    assert_int_gt(frame[3], n[3] / 2);   /* the label strip: the frame */
    assert_int_gt(grey[3], 40);          /* with its letters */
    assert_int_equal(red[3], 0);         /* and nothing of the banner */
}

/* An operator of crane 0 of s1 (loaded) with every switch the HUD has a slot for, at w x h:
 * the worst case for the LMI panel's rows; the view has the beam on both hooks. */
static void tandem_operator(hud_info *hi, int w, int h)
{
    hud_for(hi, 110.9, 1, 1, 1); /* LMI FAILED: the frame */
    hi->w = w;
    hi->h = h;
    hi->view = R.view;
    hi->is_operator = 1;
    hi->halt = 1;
    hi->halt_key = 1;
    hi->has_heave = hi->has_config = hi->has_fast = 1;
    hi->switches =
        SIM_SW_LMI_BYPASS | SIM_SW_CONFIG_ALT | SIM_SW_HOIST_FAST | (1u << SIM_SW_HEAVE_SHIFT);
    snprintf(hi->chart_id, sizeof hi->chart_id, "alt");
}

/* The boxes that must not meet, for hi: 0 banner, 1-2 the lines under it, 3 the hook
 * camera's label, 4 the tandem panel, 5 the LMI panel, 6 HALT, 7 the state word, 8.. the
 * switch slots. Returns how many. */
#define N_LAYOUT_BOXES 12
static int layout_boxes(const hud_info *hi, float box[N_LAYOUT_BOXES][4], int *stacked)
{
    banner_boxes(hi->w, hi->h, box);
    assert_int_equal(hud_tandem_rect(hi, &box[4][0], &box[4][1], &box[4][2], &box[4][3], stacked),
                     1);
    hud_lmi_panel_rect(hi, &box[5][0], &box[5][1], &box[5][2], &box[5][3]);
    int n_slots = 0;
    hud_lmi_rows_rect(hi, box[6], box[7], &box[8], &n_slots);
    assert_int_equal(n_slots, 4);
    return 8 + n_slots;
}

static const char *const layout_name[N_LAYOUT_BOXES] = {
    "banner", "banner line 0", "banner line 1", "hook label",    "tandem panel",  "LMI panel",
    "HALT",   "state word",    "switch slot 0", "switch slot 1", "switch slot 2", "switch slot 3"};

/* 1 when box a lies inside box b. */
static int box_inside(const float a[4], const float b[4])
{
    return a[0] >= b[0] && a[1] >= b[1] && a[0] + a[2] <= b[0] + b[2] && a[1] + a[3] <= b[1] + b[3];
}

static int is_frame_purple(const uint8_t *c) /* LMI FAILED's frame (0.55, 0.1, 0.55) */
{
    return c[0] > 110 && c[2] > 110 && c[1] < 60 && abs(c[0] - c[2]) < 30;
}

static int is_switch_cyan(const uint8_t *c) /* a switch that is on (0.4, 0.9, 1) */
{
    return c[1] > 150 && c[2] > 170 && c[0] < 0.75 * c[1];
}

static int is_halt_red(const uint8_t *c) /* HALT and LMI BYPASS (1, 0.2, 0.1) */
{
    return c[0] > 170 && c[1] < 90 && c[2] < 80;
}

static int is_white_text(const uint8_t *c)
{
    return c[0] > 200 && c[1] > 200 && c[2] > 200;
}

static void test_the_tandem_panel_and_the_lmi_rows_keep_clear_at_640_px(void **state)
{
    (void)state;
    load("s1-tandem-beam.json");
    static hud_info hi;
    int top_right_from = 0;
    for (int w = 640; w <= 3840; w++) {
        float box[N_LAYOUT_BOXES][4];
        int stacked = 0;
        tandem_operator(&hi, w, 480);
        int n = layout_boxes(&hi, box, &stacked);
        if (!stacked && !top_right_from)
            top_right_from = w;
        for (int i = 0; i < n; i++)
            for (int j = i + 1; j < n; j++) {
                if ((i == 1 && j == 2) || (i >= 6 && j == 5) || (j >= 6 && i == 5))
                    continue; /* the banner's lines are one column; the rows are in the panel */
                if (boxes_meet(box[i], box[j]))
                    fail_msg("at %d px the %s (%.0f, %.0f, %.0f x %.0f) meets the %s (%.0f, %.0f, "
                             "%.0f x %.0f)",
                             w, layout_name[i], box[i][0], box[i][1], box[i][2], box[i][3],
                             layout_name[j], box[j][0], box[j][1], box[j][2], box[j][3]);
            }
        for (int i = 6; i < n; i++)
            if (!box_inside(box[i], box[5]))
                fail_msg("at %d px the %s (%.0f, %.0f, %.0f x %.0f) is not inside the LMI panel", w,
                         layout_name[i], box[i][0], box[i][1], box[i][2], box[i][3]);
    }
    printf("the tandem panel stands top right from %d px, under the LMI panel below that\n",
           top_right_from);
    assert_int_gt(top_right_from, 640);
    assert_int_le(top_right_from, 1280);

    /* drawn at 640x480 with a STOP on the banner and the hook camera's frame */
    tandem_operator(&hi, SMALL_W, SMALL_H);
    snprintf(hi.signal, sizeof hi.signal, "STOP");
    snprintf(hi.signal_who, sizeof hi.signal_who, "from ground");
    snprintf(hi.horn, sizeof hi.horn, "HORN A");
    gfx_hook_inset_rect(SMALL_W, SMALL_H, &hi.inset[0], &hi.inset[1], &hi.inset[2], &hi.inset[3]);
    static uint8_t img[SMALL_W * SMALL_H * 3];
    draw_small(&hi, 0, "tandem-lmi-640", img);
    float box[N_LAYOUT_BOXES][4];
    int stacked = 0, n = layout_boxes(&hi, box, &stacked);
    assert_int_equal(stacked, 1);
    int red[N_LAYOUT_BOXES] = {0}, dark[N_LAYOUT_BOXES] = {0}, white[N_LAYOUT_BOXES] = {0},
        purple[N_LAYOUT_BOXES] = {0}, cyan[N_LAYOUT_BOXES] = {0}, all[N_LAYOUT_BOXES] = {0};
    for (int i = 0; i < n; i++) {
        red[i] = count_box(img, box[i], is_halt_red);
        dark[i] = count_box(img, box[i], is_frame);
        white[i] = count_box(img, box[i], is_white_text);
        purple[i] = count_box(img, box[i], is_frame_purple);
        cyan[i] = count_box(img, box[i], is_switch_cyan);
        all[i] = count_box(img, box[i], is_any);
        printf("640x480 %-13s (%3.0f, %3.0f, %3.0f x %3.0f): %5d px, red %4d, dark %5d, white "
               "%4d, purple %4d, cyan %4d\n",
               layout_name[i], box[i][0], box[i][1], box[i][2], box[i][3], all[i], red[i], dark[i],
               white[i], purple[i], cyan[i]);
    }
    assert_int_gt(red[0], all[0] * 3 / 4); /* the banner: red but for its lettering */
    assert_int_equal(dark[0], 0);          /* nothing dark over it: no panel */
    assert_int_gt(dark[4], all[4] / 2);    /* the tandem panel: its backing */
    assert_int_gt(white[4], 100);          /* with the cranes' lines */
    assert_int_gt(red[6], 20);             /* HALT */
    assert_int_equal(purple[6], 0);
    assert_int_gt(purple[7], 400); /* the frame, in the state word's box */
    assert_int_gt(white[7], 40);   /* with LMI FAILED on it */
    assert_int_gt(red[8], 20);     /* LMI BYPASS (F4) */
    for (int i = 8; i < n; i++) {
        assert_int_equal(purple[i], 0); /* no frame over a switch */
        if (i > 8)
            assert_int_gt(cyan[i], 20); /* HEAVE CRANE, CHART alt, HOIST FAST */
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_cab_view_shows_the_tower_cranes_jib),
        cmocka_unit_test(test_the_cab_view_shows_the_crawlers_boom),
        cmocka_unit_test(test_the_cab_view_shows_the_knuckle_booms_jib),
        cmocka_unit_test(test_from_the_s0_roof_the_landing_pad_is_in_view),
        cmocka_unit_test(test_from_the_s4_platform_the_foundation_is_in_view),
        cmocka_unit_test(test_a_ground_vantage_point_looks_at_the_load),
        cmocka_unit_test(test_the_hook_camera_inset_looks_down_on_the_load),
        cmocka_unit_test(test_the_scene_has_a_compass_rose_with_north_along_y),
        cmocka_unit_test(test_the_task_briefing_gives_the_lift_plan_and_draws_the_tolerance),
        cmocka_unit_test(test_messages_collapse_repeats_and_show_the_newest_three),
        cmocka_unit_test(test_paused_is_drawn_for_an_operator),
        cmocka_unit_test(test_the_bar_is_red_under_cut_out_and_its_text_readable),
        cmocka_unit_test(test_the_load_chart_panel_marks_the_row_the_chart_rates_the_radius_with),
        cmocka_unit_test(test_shadows_fall_on_roofs_pads_and_truck_beds),
        cmocka_unit_test(test_shadows_fall_on_box_sides_and_on_the_crane),
        cmocka_unit_test(test_ropes_stay_continuous_at_a_distance),
        cmocka_unit_test(test_the_hook_block_is_drawn_with_its_own_yaw),
        cmocka_unit_test(test_the_vessel_is_drawn_where_the_deck_has_heaved_it),
        cmocka_unit_test(test_the_s5_deck_target_moves_with_the_heaving_deck),
        cmocka_unit_test(test_the_signal_persons_figure_reads_from_the_cabs_of_s0_and_s4),
        cmocka_unit_test(test_the_instructor_moves_the_lmi_panel),
        cmocka_unit_test(test_the_instructors_help_fits_the_window),
        cmocka_unit_test(test_the_hook_cameras_label_keeps_clear_of_the_banner_at_640_px),
        cmocka_unit_test(test_the_tandem_panel_and_the_lmi_rows_keep_clear_at_640_px),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
