/*
 * gfx_local.h: internals of the windowed client (library client_gfx), shared by its files
 * and by the render tests. Nothing outside client/ and tests/render/ includes it.
 *
 * The split, one concept per file:
 *   gfx_math.c    4x4 matrices, cameras -> view-projection, projecting points (pure)
 *   gfx_camera.c  the camera list of a scenario (cab, vantage points, free, follow) (pure)
 *   gfx_scene.c   the box instances of a frame: site, cranes, ropes, bodies, figures (pure)
 *   gfx_png.c     a dependency-free PNG writer (stored deflate) and its reader (pure)
 *   gfx_gl.c      everything OpenGL: shaders, instanced boxes, ground, planar shadows, 2D
 *   hud_font.c    stb_truetype: the font atlas (pure, CPU)
 *   hud_draw.c    the 2D batch and the HUD panels (LMI, events, signal, roster, help, the
 *                 replay timeline, the recording picker)
 *   input_map.c   key maps per crane family and role, the gamepad mapping file
 *   win_glfw.c    everything GLFW: the window, keys, mouse, gamepads
 *   win_app.c     the windowed mode's main loop (windowed_run)
 *
 * Frame-loop rule: nothing here allocates after setup; instance lists and 2D batches are
 * fixed arrays sized at scene build.
 */
#ifndef CRANE_GFX_LOCAL_H
#define CRANE_GFX_LOCAL_H

#include "client.h"

#include <stddef.h>
#include <stdint.h>

/* ------------------------------------------------------------------------------------------
 * Math (gfx_math.c). Matrices are column-major floats, as GL takes them.
 */
typedef struct {
    float m[16];
} gfx_mat4;

typedef struct {
    vec3 eye;
    vec3 fwd; /* unit view direction */
    vec3 up;  /* approximate up (z); orthogonalised in the view matrix */
    double fovy_rad;
    double znear, zfar;
} gfx_camera;

gfx_mat4 gfx_mat4_identity(void);
gfx_mat4 gfx_mat4_mul(const gfx_mat4 *a, const gfx_mat4 *b); /* a * b */
gfx_mat4 gfx_mat4_perspective(double fovy_rad, double aspect, double znear, double zfar);
gfx_mat4 gfx_mat4_ortho(double l, double r, double b, double t, double n, double f);
gfx_mat4 gfx_mat4_look(vec3 eye, vec3 fwd, vec3 up);
/* Box model matrix: rotation r (row-major 3x3 as in xform) * scale(half) then translate. */
gfx_mat4 gfx_mat4_box(const double *r9, vec3 center, vec3 half);
/* The camera's view-projection for a viewport of this aspect (width / height). */
gfx_mat4 gfx_camera_viewproj(const gfx_camera *c, double aspect);
/* Projects world point p to pixel coordinates of a w x h image (x right, y down from the
 * top row, as a PNG stores it). Returns 1 when p is in front of the camera and inside the
 * image, 0 otherwise (px, py are still written when in front). */
int gfx_project(const gfx_mat4 *vp, vec3 p, int w, int h, double *px, double *py);

vec3 gfx_v3add(vec3 a, vec3 b);
vec3 gfx_v3sub(vec3 a, vec3 b);
vec3 gfx_v3scale(vec3 a, double s);
vec3 gfx_v3cross(vec3 a, vec3 b);
double gfx_v3dot(vec3 a, vec3 b);
double gfx_v3len(vec3 a);
vec3 gfx_v3norm(vec3 a);
vec3 gfx_xapply(const xform *f, vec3 p);
/* Rotation matrix (row-major) of a unit quaternion. */
void gfx_quat_to_r9(quat q, double r[9]);

/* ------------------------------------------------------------------------------------------
 * Cameras (gfx_camera.c).
 */
typedef enum {
    GFX_CAM_CAB = 0,     /* index: crane */
    GFX_CAM_VANTAGE = 1, /* index: vantage point */
    GFX_CAM_FREE = 2,    /* instructor orbit / fly camera */
    GFX_CAM_FOLLOW = 3,  /* orbits the first load (or hook) */
} gfx_cam_kind;

#define GFX_MAX_CAMS (SIM_MAX_CRANES + SIM_MAX_VANTAGES + 2)

typedef struct {
    gfx_cam_kind kind;
    int index;
    char name[SIM_ID_LEN + 8];
    /* free look / orbit state */
    double yaw, pitch; /* look offsets (cab, vantage) or orbit angles (free, follow) */
    double dist;       /* orbit distance (free, follow) */
    vec3 target;       /* orbit centre (free) */
    int look_hook;     /* cab: aim at the hook block instead of along the boom */
    double walk;       /* raised vantage point: metres walked along the edge */
} gfx_cam;

typedef struct {
    int n;
    gfx_cam cam[GFX_MAX_CAMS];
    int current;
} gfx_camlist;

/* Fills the camera list of a scenario: "cab" (or "cab:CRANE" for each crane after the
 * first), every vantage point by its id, "free", "follow". */
void gfx_camlist_init(gfx_camlist *cl, const scenario *s);
/* Index of the camera with this name, or -1. */
int gfx_camlist_find(const gfx_camlist *cl, const char *name);
/* The camera of entry cam for the view v at server time t. */
gfx_camera gfx_cam_compute(const gfx_cam *cam, const scenario *s, const proto_view *v, double t);
/* A vantage point's camera with look offsets (radians; 0, 0: looking at look_at). */
gfx_camera gfx_camera_vantage(const vantage_def *vp, double yaw, double pitch);
/* The structure (obstacle index) whose top vantage point v stands on: one under its
 * position with its top at most 2.5 m below it; -1 for a point on the ground. */
int gfx_vantage_platform(const scenario *s, int v);
/* Where vantage point v puts the eye: on a structure's top, standing height at the edge
 * nearest its look_at (inset 0.4 m), `walk` metres along the edge (counter-clockwise seen
 * from above; the edge wraps round); on the ground its position. */
vec3 gfx_vantage_eye(const scenario *s, int v, double walk);
/* What vantage point v watches in view (may be NULL): a raised one its look_at (the landing
 * area), one on the ground (its eye at most 3 m over the surface below) the first load,
 * any other (a high overview) its look_at. */
vec3 gfx_vantage_look(const scenario *s, int v, const proto_view *view);
/* The camera of vantage point v walked `walk` m, looking at `look` with offsets. */
gfx_camera gfx_camera_vantage_at(const scenario *s, int v, double walk, vec3 look, double yaw,
                                 double pitch);
/* The hook camera of crane c: from just under tip 0 (the trolley, the boom head) straight
 * down along the rope, the picture's top towards the boom's direction out. */
gfx_camera gfx_camera_hook(const scenario *s, int c, const proto_view *v, double t);
/* The signal person's figure: feet GFX_FIGURE_EYE under its vantage point's position, the
 * hard hat's top GFX_FIGURE_TOP over the feet (gfx_scene.c draws it). */
#define GFX_FIGURE_EYE 1.7
#define GFX_FIGURE_TOP 1.85
/* The signal vantage point with this id, else the scenario's first signal_* one; -1 none. */
int gfx_signal_vantage(const scenario *s, const char *id);
/* The signal inset's camera: the figure of vantage point v as seen from the viewer's side
 * (eye: the viewer's), close up: GFX_SIGNAL_DIST m from it on the bearing towards eye, at
 * most GFX_SIGNAL_MAX_EL above or below its middle, the field of view such that the figure
 * fills GFX_SIGNAL_FILL of the picture's height. Left and right are the viewer's. */
#define GFX_SIGNAL_FILL 0.7
#define GFX_SIGNAL_DIST 6.0
#define GFX_SIGNAL_MAX_EL 0.35 /* rad, 20 degrees */
gfx_camera gfx_camera_signal(const scenario *s, int v, vec3 eye);
/* The signal inset (portrait, 3:4) in a win_w x win_h window (pixels, y down): the right
 * edge, under the hook camera's inset when that is shown (hook_shown), else where it goes. */
void gfx_signal_inset_rect(int win_w, int win_h, int hook_shown, int *x, int *y, int *w, int *h);
/* The hook camera's inset in a win_w x win_h window (pixels, y down): the top right, below
 * the signal banner and the lines under it (hud_banner_line_y), its label strip included, so
 * that nothing of them overlaps at any window width. */
void gfx_hook_inset_rect(int win_w, int win_h, int *x, int *y, int *w, int *h);
/* Index of the first load body (or the first body) the follow camera tracks, or -1. */
int gfx_scene_first_load(const scenario *s);

/* ------------------------------------------------------------------------------------------
 * Scene (gfx_scene.c): box instances, drawn with one unit-cube mesh.
 */
typedef struct {
    float model[16];
    float color[4]; /* rgb; a = 1 (opaque), GFX_LINE_ALPHA: a line (below) */
} gfx_inst;
/* The alpha of a box that is a line along its z axis (a rope, a plumb line): the renderer
 * widens its x and y to at least GFX_LINE_MIN_PX pixels on screen, so that a rope far
 * away stays continuous. Drawn opaque like every box. */
#define GFX_LINE_ALPHA 2.0f
#define GFX_LINE_MIN_PX 1.2

#define GFX_MAX_INST (SIM_MAX_OBSTACLES + 1024)

/* Scenarios with a moving deck are at sea: the scenario format has no sea level, so the
 * sea surface is drawn at z = 0 (its ground_z is the sea bed) and a vessel deck of
 * GFX_DECK_HALF_X x GFX_DECK_HALF_Y (half sizes) and GFX_DECK_DEPTH under the deck-mounted
 * crane(s), moving with the deck, unless the scenario gives its vessel as obstacles on the
 * deck (on_deck), which are drawn where the deck's motion puts them instead. */
#define GFX_SEA_Z 0.0
#define GFX_DECK_HALF_X 6.0
#define GFX_DECK_HALF_Y 5.0
#define GFX_DECK_DEPTH 4.0
#define GFX_COLOR_DECK 0.36f, 0.39f, 0.44f

/* Colours the render tests look for. */
#define GFX_COLOR_LOAD 0.95f, 0.38f, 0.04f
#define GFX_COLOR_STRUCTURE_OBST 0.55f, 0.58f, 0.66f
#define GFX_COLOR_SUPPORT_OBST 0.62f, 0.46f, 0.27f
#define GFX_COLOR_TARGET 0.10f, 0.80f, 0.30f
#define GFX_COLOR_CRANE 0.93f, 0.77f, 0.10f
#define GFX_COLOR_MARK 0.90f, 0.10f, 0.60f

/* A surface the shadows also fall on besides the ground: the top of a pad, a roof, a truck
 * bed (an obstacle's top face, a rectangle turned by yaw about its centre). */
typedef struct {
    double cx, cy, hx, hy; /* centre and half sizes (m) */
    double c, s;           /* cos and sin of the yaw */
    double z;              /* height of the top */
} gfx_recv;
/* The shadow receivers a scene keeps: the first obstacles with a top above the ground. */
#define GFX_MAX_RECV 32

/* A face the suspended bodies' shadows fall on (a box's side that looks towards the sun, a
 * crane part's face): a rectangle round c with unit axes e1, e2 and half sizes h1, h2, its
 * outward normal n (n . sun > 0). */
typedef struct {
    vec3 c, n, e1, e2;
    double h1, h2;
} gfx_wall;
#define GFX_MAX_WALLS 512

typedef struct {
    int n;
    gfx_inst inst[GFX_MAX_INST];
    int n_static;    /* obstacles and targets come first and never change */
    /* the faces shadows fall on besides the tops (the obstacles' first, n_static_walls of
     * them, then the cranes' of this frame), and the instances that cast on them (the hook
     * blocks and loads, cast_first .. cast_first + cast_n - 1) */
    int n_walls, n_static_walls;
    gfx_wall walls[GFX_MAX_WALLS];
    int cast_first, cast_n;
    int ground;      /* 1: draw the ground plane (with the grid) and the shadows */
    int sea;         /* 1: the plane is the sea surface (plain water, no grid) */
    double ground_z; /* height of that plane (the sea: GFX_SEA_Z) */
    double shadow_z; /* height of the plane the shadows fall on (the same plane) */
    int n_recv;      /* obstacle tops the shadows fall on too (gfx_recv) */
    gfx_recv recv[GFX_MAX_RECV];
    int signal; /* signal the figures show (-1 none) */
    int signal_slowly;
    int hide_vantage; /* no figure at this vantage (the camera stands there) */
    int show_target;  /* the target whose tolerances are drawn on the ground (-1 none) */
} gfx_scene;

/* Builds the static part (ground plane, obstacles, targets). */
void gfx_scene_build(gfx_scene *sc, const scenario *s);
/* Rebuilds the dynamic part for view v at time t: cranes from their part boxes in the DH
 * frames of the interpolated axes, ropes and slings, hook blocks, loads, the landing mark,
 * and the signal persons' figures at the signal vantage points. No allocation. */
void gfx_scene_update(gfx_scene *sc, const scenario *s, const proto_view *v, double t);
/* Where the compass rose lies (its centre on the ground; north's arm runs 3.5 m along +y,
 * the others 2 m): a clear spot 12-30 m from the site's centre. */
vec3 gfx_scene_compass(const scenario *s);
/* Unit vector towards the sun: the light of the boxes and the direction the shadows fall
 * along (away from it). */
vec3 gfx_sun_dir(void);
/* Where the sun's shadow of point p falls on the plane z = plane_z (p itself when it is
 * below the plane): the point the renderer's planar shadow maps p to. */
vec3 gfx_shadow_point(vec3 p, double plane_z);
/* Height of the highest surface (ground or obstacle top) under (x, y) not above below_z. */
double gfx_scene_surface_z(const scenario *s, double x, double y, double below_z);
/* The obstacle whose top is that surface (the highest top at or below below_z whose
 * footprint holds x, y), or -1 for the ground. */
int gfx_scene_surface_obstacle(const scenario *s, double x, double y, double below_z);

/* ------------------------------------------------------------------------------------------
 * PNG (gfx_png.c, with stb_image_write and stb_image).
 */
/* rgb: w*h*3 bytes; bottom_up: rows start at the bottom (glReadPixels). 0 or -1. */
int gfx_png_write(const char *path, const uint8_t *rgb, int w, int h, int bottom_up);
/* Reads any PNG (grey, palette, RGBA are converted) into a malloc'd 8-bit RGB buffer
 * (caller frees), top row first. 0 or -1. */
int gfx_png_read(const char *path, uint8_t **rgb, int *w, int *h);

/* ------------------------------------------------------------------------------------------
 * Font (hud_font.c) and the 2D layer (hud_draw.c).
 */
#define HUD_FONT_SIZES 3 /* small 15 px, medium 22 px, large 56 px */
#define HUD_ATLAS_W 1024
#define HUD_ATLAS_H 512

typedef struct {
    float x0, y0, x1, y1; /* atlas pixels */
    float xoff, yoff, xadvance;
} hud_glyph;

typedef struct {
    uint8_t *atlas; /* HUD_ATLAS_W x HUD_ATLAS_H alpha; texel (0,0) is opaque white */
    hud_glyph g[HUD_FONT_SIZES][96];
    float px[HUD_FONT_SIZES];
    int ok;
} hud_font;

/* Loads the TTF at path (NULL: DejaVu Sans) and bakes the atlas. 0 or -1 (err filled);
 * without a font, text is drawn as nothing and the rest of the HUD still works. */
int hud_font_load(hud_font *f, const char *path, char *err, size_t errlen);
void hud_font_free(hud_font *f);

typedef struct {
    float x, y, u, v;
    float r, g, b, a;
} hud_vert;

#define HUD_MAX_VERTS (6 * 8192)
#define HUD_MAX_BACKDROPS 8

/* v: the overlay, drawn over the scene in order with blending. back: opaque panel
 * backgrounds, drawn before the scene into colour and depth at the near plane, so the scene
 * is not shaded where a panel hides it (under llvmpipe a blended panel over a shaded scene
 * cost about 0.8 ms a frame); the overlay's texts and bars go on top of them. */
typedef struct {
    int n, n_back;
    hud_vert v[HUD_MAX_VERTS];
    hud_vert back[6 * HUD_MAX_BACKDROPS];
    const hud_font *font;
} hud_batch;

void hud_batch_clear(hud_batch *b);
void hud_rect(hud_batch *b, float x, float y, float w, float h, const float rgba[4]);
/* An opaque panel background (window pixels, y down) under everything of the overlay;
 * ignored beyond HUD_MAX_BACKDROPS. */
void hud_backdrop(hud_batch *b, float x, float y, float w, float h, const float rgb[3]);
/* Draws text with its baseline at y; returns the advance width. */
float hud_text(hud_batch *b, int size, float x, float y, const float rgba[4], const char *s);
float hud_text_width(const hud_font *f, int size, const char *s);
/* s into out (n bytes), cut to at most w pixels at font size `size`, ending in "..." when
 * cut. */
void hud_fit_text(const hud_font *f, int size, char *out, size_t n, const char *s, float w);

/* What the HUD shows; filled by win_app.c each frame. HUD_MAX_MSGS is the log (F2); the
 * screen shows the newest HUD_SHOWN_MSGS of the last HUD_MSG_LIFE_S seconds. */
#define HUD_MAX_MSGS 64
#define HUD_SHOWN_MSGS 3
#define HUD_MSG_LIFE_S 12.0
#define HUD_MAX_ROSTER 16

/* A replay session's timeline (docs/operating.md, "Replay"), from the newest
 * MSG_REPLAY_STATUS and the session's MSG_REPLAY_MARKS. */
typedef struct {
    int on;      /* 1 in a replay session: the timeline is drawn */
    double step; /* the step shown, first..last (advanced between statuses while playing) */
    uint64_t first, last;
    double dt; /* s per step: time = step * dt */
    float speed;
    int playing;
    uint32_t divergences;          /* stored hashes the re-simulation did not match */
    int diverged;                  /* 1 once a replay_diverged event named its step */
    uint64_t diverged_step;        /* the first such step */
    const msg_replay_marks *marks; /* owned by the client core */
} hud_replay;

/* The instructor's recording picker (the catalog, MSG_RECORDING_LIST). */
typedef struct {
    int open;
    int waiting;                                /* asked, no answer yet */
    int sel;                                    /* 0..list->n - 1 (0 when the list is empty) */
    const msg_recording_list *list;             /* owned by the client core */
    char when[PROTO_MAX_RECORDINGS_LISTED][24]; /* each row's local start time */
} hud_picker;

/* The task briefing (F10): the task in words, the lift plan's numbers, and while the load
 * moves its distance and heading error to the target. */
typedef struct {
    int open;
    const char *task;     /* the scenario's /task/description (may be "") */
    int has_plan;         /* a load, a target and a crane with a chart */
    double load_kg;       /* the LMI's total: load, hook block, rigging, additional */
    double pick_r, set_r; /* radius at the pick and at the set point (m) */
    double crit_r;        /* the critical point: the longer of the two */
    double crit_cap_kg;   /* rated capacity there (the next-longer-radius rule) */
    double crit_pct;      /* load / that capacity, % */
    int has_target;
    int moving;            /* the load is off its start (more than 0.2 m) */
    double dist_m, dz_m;   /* horizontal distance and height of the load above the target */
    double yaw_err_deg;    /* heading error (modulo 180: the load is symmetric) */
    double tol_m, tol_deg; /* the target's tolerances */
} hud_briefing;

/* The load chart panel (the \ key, docs/operating.md): the rows of the chart in use with
 * the current point marked, as a real LMI's chart page shows them, and the readings that go
 * with the point. Filled by win_app.c from the view for the crane the LMI panel shows. */
typedef struct {
    int open;
    int chart;           /* the chart in use: index into the crane's charts (the F3 knob's) */
    double boom_len_m;   /* boom length, foot pin to boom head (luffing booms; 0: none) */
    double hook_above_m; /* hook above the surface under it: a roof, a pad, a truck bed */
    char hook_over[SIM_ID_LEN]; /* that surface: an obstacle id, "ground" or "water" */
    double line_pull_n;         /* hoist rope tension per part of line */
    int parts;                  /* parts of line (falls) of the crane's first hoist rope; 0 none */
} hud_chart;

/* How many chart rows the panel lists at once (a window round the marked row). */
#define HUD_CHART_ROWS 9

typedef struct {
    int w, h;
    int role; /* proto_role */
    int crane;
    int imperial;
    int help;
    int paused;
    const scenario *scn;
    const proto_view *view;
    double t;
    /* derived for crane `crane` (or 0) */
    double radius_m, boom_deg, trolley_m, hook_z, load_kg, capacity_kg, capacity_pct;
    int has_boom, has_trolley, cutout, warning, halt;
    int lmi_state;        /* hud_lmi_state */
    int has_radius;       /* a slewing crane: radius from its slew axis (a gantry has none) */
    int has_chart;        /* a load chart: rated capacity and the capacity bar */
    int has_slew;         /* slew angle shown */
    double slew_deg;      /* slew angle, 0..360 */
    const char *hook_ref; /* what the hook height is measured from ("ground", "water") */
    int halt_key;         /* 1: the viewer has the halt key (operator): "HALT (G)" */
    int inset[4];         /* the hook camera's inset x, y, w, h (w 0: none): its frame and label */
    int sig_inset[4];     /* the signal person's inset x, y, w, h (w 0: none): frame and label */
    hud_briefing brief;   /* F10: the task briefing */
    hud_chart chartp;     /* the \ key: the load chart panel */
    int collapsed;        /* instructor's H: the LMI and status panels as one line each */
    float panel_dx, panel_dy; /* the instructor's move of the LMI panel (and what stacks
                               * under it: load chart, briefing) from its place, pixels */
    /* the operator's switches (their own crane; 0 for the other roles) and which of them
     * the crane has: the HUD's switch lines */
    uint32_t switches;
    int has_heave, has_config, has_fast, is_operator;
    char chart_id[SIM_ID_LEN];
    double wind_mps, wind_dir_rad;
    /* messages, oldest first; a repeat of the newest raises its count instead */
    int n_msgs;
    char msg[HUD_MAX_MSGS][128];
    double msg_t[HUD_MAX_MSGS]; /* when it (its newest repeat) came */
    float msg_rgb[HUD_MAX_MSGS][3];
    int msg_count[HUD_MAX_MSGS]; /* 1, or how many times it came in a row */
    int log_open;                /* F2: the whole log instead of the newest three */
    double now;
    /* current hand signal */
    char signal[2 * SIM_ID_LEN + 2];
    char signal_who[PROTO_NAME_LEN + 2 * SIM_ID_LEN];
    int signal_slowly;
    double signal_t;
    char horn[8 + SIM_MAX_CRANES * (SIM_ID_LEN + 2)]; /* "HORN TC1": whose horn sounds, or "" */
    /* a signal person of a session of two or more cranes: the crane the next signals go to
     * ("SIGNALS TO A  (Tab)"), "" otherwise */
    char signal_to[SIM_ID_LEN + 40];
    /* connection */
    uint32_t rtt_ms;
    double link_loss_pct; /* snapshots lost on the way, over the last CL_LOSS_WINDOW, % */
    double loss_pct;      /* snapshots the core dropped, % */
    double snap_rate;     /* snapshots per second, last second */
    double delay_ms;
    int n_roster;
    char roster[HUD_MAX_ROSTER][PROTO_NAME_LEN + 2 * SIM_ID_LEN + 4];
    const char *camera;
    const char *help_text;
    char status[128]; /* instructor: wind, session selection, faults */
    double fps;
    hud_replay replay;
    hud_picker picker;
} hud_info;

/* What the load moment limiter is doing, as its panel says it. */
typedef enum {
    HUD_LMI_NORMAL = 0,
    HUD_LMI_WARNING,  /* at 90 % or more (1 % hysteresis) */
    HUD_LMI_CUTOUT,   /* the motions that raise the load moment are blocked */
    HUD_LMI_BYPASSED, /* the operator's key switch overrides it */
    HUD_LMI_FAILED,   /* out of service (an instructor's fault): it limits nothing */
    HUD_LMI_NONE,     /* the crane has no load chart */
} hud_lmi_state;

/* The state the panel shows from the limiter's flags and what overrides them: a failed
 * limiter first, then the bypass switch, then cut-out, warning, normal. */
int hud_lmi_state_of(int has_chart, int warning, int cutout, int bypassed, int failed);
/* The state's word on the panel ("NORMAL", "WARNING", "CUT-OUT", "BYPASSED", "LMI FAILED"). */
const char *hud_lmi_state_name(int state);
/* The bar's fill: the capacity band of pct (hud_capacity_color), raised to the state's
 * colour, so the bar is red whenever the label says CUT-OUT and never yellow under it. */
void hud_lmi_bar_color(int state, double pct, float rgba[4]);

/* The row of chart ch that rates radius r by the next-longer-radius rule (the first row
 * whose radius is r or more), -1 beyond the last row. */
int hud_chart_row(const chart_def *ch, double radius_m);
/* The load chart panel's rows as drawn: up to max (HUD_CHART_ROWS) lines of text into rows,
 * the window of the chart round the marked row; *first is the chart row of the first line
 * and *marked the line of the marked row (-1: the radius is beyond the chart). Returns the
 * number of lines, 0 when the crane has no chart. */
int hud_chart_lines(const hud_info *hi, char rows[][48], int max, int *first, int *marked);
/* The panel's rectangle (under the LMI panel) and the baseline of its first row line
 * (window pixels, y down); row i's baseline is y0 + i * HUD_CHART_ROW_H. */
void hud_chart_rect(const hud_info *hi, float *x, float *y, float *w, float *h, float *y0);
#define HUD_CHART_ROW_H 18.0f

/* Fills the briefing's numbers for crane c from the scenario and the view v at time t (the
 * view's: where a target on a moving deck is; the task text points into s); leaves `open`
 * alone. */
void hud_briefing_fill(hud_briefing *br, const scenario *s, const proto_view *v, int crane,
                       double t);
/* Appends a message to the HUD's log (oldest dropped when full); the same text as the
 * newest message raises its count and refreshes its time instead. */
void hud_msg_add(hud_info *hi, double now, const float rgb[3], const char *text);

/* The LMI panel's rectangle where hi puts it (panel_dx, panel_dy; window pixels, y down):
 * where an instructor grabs it to drag it. */
void hud_lmi_panel_rect(const hud_info *hi, float *x, float *y, float *w, float *h);
/* The instructor's M: the offset that puts the LMI panel at the next place of top left,
 * top right, bottom left (of a w x h window), from the place the offset dx, dy is nearest. */
void hud_lmi_panel_next(int w, int h, float *dx, float *dy);
/* Keeps a dragged panel's offset inside a w x h window (at least 40 pixels of it showing). */
void hud_lmi_panel_clamp(int w, int h, float *dx, float *dy);
/* Layout of the LMI capacity bar in window pixels (y down), at the panel's own place (the
 * instructor may move it: add panel_dx, panel_dy), for drawing and for tests. */
void hud_capacity_bar_rect(int w, int h, float *x, float *y, float *bw, float *bh);
/* The LMI panel's rows under the capacity bar, at the panel's own place (add panel_dx,
 * panel_dy), as boxes {x, y, w, h} in window pixels (y down): HALT's on the left of the
 * state row, the state word's on its right (LMI FAILED's frame is drawn within it), and the
 * operator's switch slots under that row, two to a row (*n_slots of them, at most 4; 0 for
 * the other roles). The panel is as tall as its switch rows need (hud_lmi_panel_rect). */
void hud_lmi_rows_rect(const hud_info *hi, float halt[4], float state[4], float slot[][4],
                       int *n_slots);
/* The tandem panel (a load on two or more hooks, cl_view_share): 0 when hi has none, else 1
 * and its rectangle (window pixels, y down): top right where that clears the signal banner,
 * else (*stacked = 1) in the left column right under the LMI panel at its home place (it
 * moves with the panel, and the load chart and the messages go under it). */
int hud_tandem_rect(const hud_info *hi, float *x, float *y, float *w, float *h, int *stacked);
/* The signal banner's rectangle (window pixels, y down). */
void hud_signal_banner_rect(int w, int h, float *x, float *y, float *bw, float *bh);
/* The baseline (window pixels, y down) of line i (0 or 1) of the small text centred under
 * the signal banner's place: a signal person's SIGNALS TO, then whose HORN sounds. What
 * stands under the banner on the right (the hook camera) starts below line 1. */
#define HUD_BANNER_LINES 2
float hud_banner_line_y(int w, int h, int i);
/* The baseline of the replay's deduction list's header (top right, under the banner and
 * its lines; the rows follow 20 px apart). */
float hud_deduction_list_y(int w, int h);
/* The hook camera's label strip ("HOOK CAMERA  F11", the top of its frame) for the inset at
 * x, y, w, h (gfx_hook_inset_rect): window pixels, y down. */
void hud_hook_label_rect(int x, int y, int w, int h, float *lx, float *ly, float *lw, float *lh);
/* The replay timeline's bar (first..last step, left to right) in window pixels (y down):
 * what the marks and the playhead are placed along, and where a click seeks. */
void hud_timeline_rect(int w, int h, float *x, float *y, float *bw, float *bh);
/* Formats seconds as m:ss, or h:mm:ss from an hour on (negative: 0:00). */
void hud_format_clock(char *out, size_t n, double s);
/* Fill colour of the capacity bar for a capacity %: green < 90, yellow 90-100, red >= 100. */
void hud_capacity_color(double pct, float rgba[4]);
/* Colour of the signal banner for a signal (STOP-type red, motion amber). */
void hud_signal_color(int signal, float rgba[4]);
/* Fills the batch with the whole HUD. */
void hud_draw(hud_batch *b, const hud_info *hi);

/* ------------------------------------------------------------------------------------------
 * Renderer (gfx_gl.c): the only file that calls OpenGL.
 */
typedef struct gfx_renderer gfx_renderer;

/* Needs a current GL 3.3 core context. samples: multisampling of the scene (0 off, N
 * samples, negative: automatic, 4 on a hardware renderer and none on a software one such as
 * llvmpipe, where it costs more than the rest of the frame). Compiles every shader. Returns
 * NULL (err filled) on failure. */
gfx_renderer *gfx_renderer_create(int samples, char *err, size_t errlen);
void gfx_renderer_destroy(gfx_renderer *r);
/* Uploads the font's atlas (once, after hud_font_load; before it text draws as nothing). */
void gfx_renderer_set_font(gfx_renderer *r, const hud_font *font);
/* Draws every program once, invisibly, with the state of a real frame into the current
 * framebuffer (fb_w x fb_h) and waits for it: software renderers compile their shaders at
 * the first draw that uses them, and this moves that cost out of the first real frame. */
void gfx_renderer_warm_up(gfx_renderer *r, int fb_w, int fb_h);
/* Draws the scene from the camera into the default framebuffer (fb_w x fb_h pixels), then
 * the 2D batch on top (b may be NULL). */
void gfx_renderer_draw(gfx_renderer *r, const gfx_scene *sc, const gfx_camera *cam, int fb_w,
                       int fb_h, const hud_batch *b, int win_w, int win_h);
/* Draws the scene from cam into the inset x, y, w, h (window pixels of a fb_w x fb_h
 * framebuffer, y down from the top) over what is there, HUD included: the hook camera's
 * picture in the picture. No HUD of its own; not multisampled. */
void gfx_renderer_draw_inset(gfx_renderer *r, const gfx_scene *sc, const gfx_camera *cam, int x,
                             int y, int w, int h, int fb_w, int fb_h);
/* The multisampling in use (0: none). */
int gfx_renderer_samples(const gfx_renderer *r);
/* Reads the back buffer as RGB, bottom row first, into rgb (w*h*3 bytes). */
void gfx_renderer_read(gfx_renderer *r, int w, int h, uint8_t *rgb);
/* GL_RENDERER / GL_VERSION strings for messages. */
const char *gfx_renderer_info(const gfx_renderer *r);

/* ------------------------------------------------------------------------------------------
 * Window (win_glfw.c): the only file that calls GLFW. Key codes are GLFW's numbers.
 */
enum {
    WK_SPACE = 32,
    WK_APOSTROPHE = 39,
    WK_COMMA = 44,
    WK_MINUS = 45,
    WK_PERIOD = 46,
    WK_SLASH = 47,
    WK_0 = 48,
    WK_1 = 49,
    WK_9 = 57,
    WK_SEMICOLON = 59,
    WK_EQUAL = 61,
    WK_A = 65, /* 'A'..'Z' are 65..90 */
    WK_LBRACKET = 91,
    WK_BACKSLASH = 92,
    WK_RBRACKET = 93,
    WK_ESCAPE = 256,
    WK_ENTER = 257,
    WK_TAB = 258,
    WK_BACKSPACE = 259,
    WK_RIGHT = 262,
    WK_LEFT = 263,
    WK_DOWN = 264,
    WK_UP = 265,
    WK_PAGE_UP = 266,
    WK_PAGE_DOWN = 267,
    WK_HOME = 268,
    WK_END = 269,
    WK_F1 = 290, /* F1..F12 are 290..301 */
    WK_LSHIFT = 340,
    WK_LCTRL = 341,
    WK_RSHIFT = 344,
    WK_RCTRL = 345,
    WK__COUNT = 349,
};
#define WK_LETTER(c) (WK_A + ((c) - 'A'))
#define WK_F(n) (WK_F1 + (n)-1)

#define WIN_MAX_PRESSES 64

typedef struct {
    uint8_t down[WK__COUNT];
    int pressed[WIN_MAX_PRESSES]; /* keys pressed since the last poll, in order */
    int n_pressed;
    int shift, ctrl;
    double mouse_x, mouse_y, mouse_dx, mouse_dy, scroll;
    int mouse_left, mouse_right, mouse_middle;
    int gamepad; /* 1 when a gamepad is present */
    float pad_axes[6];
    uint8_t pad_buttons[15];
    uint8_t pad_pressed[15]; /* edges since the last poll */
} win_input;

typedef struct win_window win_window;

typedef struct {
    int width, height; /* window size; 0: 1280 x 720 */
    int fullscreen;
    int vsync;
    const char *title;
} win_config;

/* Connects to the display (glfwInit). 0, or -1 (err filled: no display). Cheap to call again;
 * win_create calls it too. Lets the caller find out about a missing display before it
 * starts anything else. */
int win_init(char *err, size_t errlen);
/* Undoes win_init when no window was created (win_destroy does it otherwise). */
void win_terminate(void);
/* Creates the window with a current GL 3.3 core context, with a depth and a stencil buffer
 * and without multisampling (the renderer multisamples into its own framebuffer). NULL (err
 * filled) on failure. */
win_window *win_create(const win_config *cfg, char *err, size_t errlen);
void win_destroy(win_window *w);
/* Polls events into *in (presses and deltas since the last poll). */
void win_poll(win_window *w, win_input *in);
int win_should_close(const win_window *w);
void win_request_close(win_window *w);
void win_swap(win_window *w);
void win_size(const win_window *w, int *win_w, int *win_h, int *fb_w, int *fb_h);
/* Captures the mouse (free look) or releases it. */
void win_capture_mouse(win_window *w, int on);

/* ------------------------------------------------------------------------------------------
 * Input maps (input_map.c).
 */
typedef struct {
    int key_pos, key_neg; /* WK_* */
    int axis;             /* index into the crane's axes, -1 unused */
    const char *label;
} input_axis_key;

typedef struct {
    int n;
    input_axis_key k[SIM_MAX_AXES];
    /* gamepad */
    float deadzone;
    int pad_axis_for[6]; /* crane axis per gamepad axis (-1 none) */
    float pad_sign[6];
    int pad_halt_button, pad_camera_button, pad_units_button;
    /* the operator's selectors (docs/operating.md): gamepad buttons, -1 none, and which ones
     * this crane has (heave compensation on a deck, a second chart, a hoist fast gear) */
    int pad_heave_button, pad_config_button, pad_fast_button, pad_bypass_button;
    int pad_horn_button; /* held: the horn, as Space is (-1 none) */
    int has_heave, has_config, has_fast;
    char help[2048];
} input_map;

/* The key map of crane c (by family and axis ids, see docs/operating.md) and the gamepad
 * mapping from the JSON file at pad_path (NULL or unreadable: the built-in default; err
 * gets a message when the file was given but bad). */
void input_map_build(input_map *m, const scenario *s, int crane, const char *pad_path, char *err,
                     size_t errlen);
/* The lever frame from keys and gamepad; halt toggles are handled by the caller. */
void input_map_levers(const input_map *m, const win_input *in, crane_input *out);
/* The operator's switches after a key press (E heave compensation off / crane / winch,
 * Q hoist gear, F3 configuration, F4 LMI key-switch), or sw unchanged for any other key or a
 * switch this crane does not have. The halt (G) stays the caller's. */
uint32_t input_map_switch_key(const input_map *m, int key, uint32_t sw);
/* The same for the gamepad buttons pressed since the last poll, the halt button included. */
uint32_t input_map_switch_pad(const input_map *m, const win_input *in, uint32_t sw);
/* 1 while the operator holds the horn: Space, or the gamepad's horn button (default RB). */
int input_map_horn(const input_map *m, const win_input *in);
/* What a key press does besides the operator's levers and switches and the signal
 * person's signals (their own tables): the binding table below, which the window's key
 * handling dispatches on and the F1 help is written from, so the two cannot drift. */
typedef enum {
    IA_NONE = 0,
    IA_QUIT,
    IA_HELP,
    IA_LOG,
    IA_BRIEF,
    IA_CHART,
    IA_HOOK_CAM,
    IA_LOOK_HOOK,
    IA_HEAD_HOME,
    IA_UNITS,
    IA_CAMERA_NEXT,
    IA_CAMERA_PREV,
    IA_VANTAGE,
    IA_FREE_CAM,
    IA_SHOT,
    IA_HALT,
    IA_SIGNAL_CRANE, /* signal person: the crane the next signals go to */
    /* instructor, live */
    IA_PAUSE,
    IA_RESET,
    IA_END,
    IA_COLLAPSE,
    IA_MOVE_PANEL,
    IA_PICKER,
    IA_WIND_DOWN,
    IA_WIND_UP,
    IA_DIR_DOWN,
    IA_DIR_UP,
    IA_GUSTS,
    IA_TURBULENCE,
    IA_GUST_NOW,
    IA_FAULT,
    IA_FAULT_SHIFT,
    IA_NEXT_CRANE,
    IA_SESSION_UP,
    IA_SESSION_DOWN,
    IA_JOIN,
    /* instructor, replay */
    IA_R_PLAY,
    IA_R_SEEK,
    IA_R_ENDS,
    IA_R_SPEED,
    IA_R_STEP,
    IA_R_MARK,
    IA_R_DEDUCTIONS,
    IA_R_BRANCH,
} input_action;

#define IB_SHIFT 1  /* the binding needs Shift held */
#define IB_CTRL 2   /* needs Ctrl held (without it: Ctrl must be up) */
#define IB_REPLAY 4 /* an instructor's key in a replay session */

typedef struct {
    int key, key_hi;  /* WK_* (key_hi: the last of a range, e.g. 1 - 9; else = key) */
    int flags;        /* IB_* */
    unsigned roles;   /* 1 << proto_role of the roles it is for */
    int action;       /* input_action */
    const char *what; /* the help's words */
} input_binding;

/* The binding table (static) and its length. */
const input_binding *input_bindings(int *n);
/* The action of a key press for role (replay: 1 for an instructor in a replay session,
 * whose replay keys come first), IA_NONE when the table binds none; *binding (may be NULL)
 * gets the row. */
int input_action_for_key(int key, int shift, int ctrl, int role, int replay,
                         const input_binding **binding);
/* A key's name as the help writes it ("F1", "Esc", "A", "[", "PgUp"). */
const char *input_key_name(int key);
/* Writes the F1 help of role into out (n bytes): the operator's crane keys (m: their
 * map), the signal person's signals, then every row of the binding table for the role. */
void input_help_build(char *out, size_t n, int role, const input_map *m);

/* Hand signal for a key press of a signal person, or -1. */
int input_signal_for_key(int key);

#endif
