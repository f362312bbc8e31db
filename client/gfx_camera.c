/*
 * gfx_camera.c: the cameras a scenario offers, and where each one is for a view.
 *   cab       the operator's seat in the crane's cab part (it moves with the slewing part),
 *             looking out through the windshield along the boom or jib: between the boom
 *             (a quarter of the way from the slew axis to the tip) and the hook, so a
 *             luffing boom and its load are both in the picture and a tower crane's jib
 *             runs out across the top; head movement adds yaw and pitch, and look_hook
 *             aims at the hook block. A crane without a cab (s3's rig) is worked from a
 *             pendant: the eye stands on the ground 8 m off, looking at the hook.
 *   VANTAGE   every scenario vantage point by id. A raised one (its position stands on a
 *             structure's top) puts the eye at standing height at the edge of that top
 *             nearest the area it must watch, so the edge does not hide the landing (a
 *             blind lift's signal person stands there), and `walk` moves it along the
 *             edge; it looks at look_at. A ground one (the eye at most 3 m over the
 *             surface below) turns to follow the load, as a person watching it does; a
 *             high overview keeps to its look_at. Free look adds yaw and pitch offsets.
 *   free      the instructor's orbit-and-fly camera around a movable centre
 *   follow    orbits the first load at a distance
 * Pure functions of the scenario, the view and the entry's look state.
 */
#include "gfx_local.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define DEG (3.14159265358979323846 / 180.0)

int gfx_scene_first_load(const scenario *s)
{
    for (int i = 0; i < s->n_bodies; i++)
        if (s->bodies[i].kind == BODY_LOAD)
            return i;
    return s->n_bodies > 0 ? 0 : -1;
}

static vec3 site_centre(const scenario *s)
{
    vec3 c = v3(0, 0, 0);
    int n = 0;
    for (int i = 0; i < s->n_cranes; i++, n++)
        c = gfx_v3add(c, s->cranes[i].position);
    for (int i = 0; i < s->n_bodies; i++, n++)
        c = gfx_v3add(c, s->bodies[i].position);
    for (int i = 0; i < s->n_targets; i++, n++)
        c = gfx_v3add(c, s->targets[i].position);
    return n ? gfx_v3scale(c, 1.0 / n) : c;
}

void gfx_camlist_init(gfx_camlist *cl, const scenario *s)
{
    memset(cl, 0, sizeof *cl);
    for (int i = 0; i < s->n_cranes && cl->n < GFX_MAX_CAMS; i++) {
        gfx_cam *c = &cl->cam[cl->n++];
        c->kind = GFX_CAM_CAB;
        c->index = i;
        if (i == 0)
            snprintf(c->name, sizeof c->name, "cab");
        else
            snprintf(c->name, sizeof c->name, "cab:%s", s->cranes[i].id);
    }
    for (int i = 0; i < s->n_vantages && cl->n < GFX_MAX_CAMS; i++) {
        gfx_cam *c = &cl->cam[cl->n++];
        c->kind = GFX_CAM_VANTAGE;
        c->index = i;
        snprintf(c->name, sizeof c->name, "%s", s->vantages[i].id);
    }
    gfx_cam *f = &cl->cam[cl->n++];
    f->kind = GFX_CAM_FREE;
    snprintf(f->name, sizeof f->name, "free");
    f->target = site_centre(s);
    f->dist = 90;
    f->yaw = -60 * DEG;
    f->pitch = 35 * DEG;
    gfx_cam *g = &cl->cam[cl->n++];
    g->kind = GFX_CAM_FOLLOW;
    snprintf(g->name, sizeof g->name, "follow");
    g->dist = 22;
    g->yaw = -120 * DEG;
    g->pitch = 20 * DEG;
}

int gfx_camlist_find(const gfx_camlist *cl, const char *name)
{
    for (int i = 0; i < cl->n; i++)
        if (strcmp(cl->cam[i].name, name) == 0)
            return i;
    /* "cab:FIRST" names the first crane's cab too */
    if (strncmp(name, "cab:", 4) == 0)
        for (int i = 0; i < cl->n; i++)
            if (cl->cam[i].kind == GFX_CAM_CAB && cl->cam[i].index == 0)
                return i;
    return -1;
}

static double clampd(double v, double lo, double hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

/* Direction fwd turned by yaw about z and tilted by pitch. */
static vec3 look_offset(vec3 fwd, double yaw, double pitch)
{
    fwd = gfx_v3norm(fwd);
    double y0 = atan2(fwd.y, fwd.x);
    double p0 = asin(clampd(fwd.z, -1, 1));
    double y = y0 + yaw, p = clampd(p0 + pitch, -89 * DEG, 89 * DEG);
    return v3(cos(p) * cos(y), cos(p) * sin(y), sin(p));
}

static gfx_camera base_camera(vec3 eye, vec3 fwd);

#define VANTAGE_EYE_M 1.7   /* a standing person's eye above what they stand on */
#define VANTAGE_INSET_M 0.4 /* how far from the very edge the feet are */
#define CAB_FOVY_DEG 70.0   /* a cab's windows see more than a 50 degree frame */

/* The structure whose top a vantage point stands on: an obstacle under its position whose
 * top is within 2.5 m below it (or -1: on the ground). */
int gfx_vantage_platform(const scenario *s, int v)
{
    const vantage_def *vp = &s->vantages[v];
    int best = -1;
    double best_top = -1e30;
    for (int o = 0; o < s->n_obstacles; o++) {
        const obstacle_def *ob = &s->obstacles[o];
        double c = cos(-ob->yaw), sn = sin(-ob->yaw);
        double dx = vp->position.x - ob->center.x, dy = vp->position.y - ob->center.y;
        double lx = c * dx - sn * dy, ly = sn * dx + c * dy;
        double top = ob->center.z + ob->half.z;
        if (fabs(lx) <= ob->half.x && fabs(ly) <= ob->half.y && top <= vp->position.z &&
            vp->position.z - top <= 2.5 && top > best_top) {
            best = o;
            best_top = top;
        }
    }
    return best;
}

/* A point of the rectangle (half sizes hx, hy) perimeter at arc length u from the corner
 * (+hx, -hy), counter-clockwise. */
static void perimeter_point(double hx, double hy, double u, double *x, double *y)
{
    double p = 4 * (hx + hy);
    u = fmod(fmod(u, p) + p, p);
    if (u < 2 * hy) {
        *x = hx, *y = -hy + u;
    } else if ((u -= 2 * hy) < 2 * hx) {
        *x = hx - u, *y = hy;
    } else if ((u -= 2 * hx) < 2 * hy) {
        *x = -hx, *y = hy - u;
    } else {
        u -= 2 * hy;
        *x = -hx + u, *y = -hy;
    }
}

/* Arc length (as perimeter_point) of the perimeter point nearest (x, y). */
static double perimeter_param(double hx, double hy, double x, double y)
{
    x = x < -hx ? -hx : x > hx ? hx : x;
    y = y < -hy ? -hy : y > hy ? hy : y;
    double d[4] = {hx - x, hy - y, x + hx, y + hy}; /* to the +x, +y, -x, -y sides */
    int k = 0;
    for (int i = 1; i < 4; i++)
        if (d[i] < d[k])
            k = i;
    switch (k) {
    case 0:
        return y + hy;
    case 1:
        return 2 * hy + (hx - x);
    case 2:
        return 2 * hy + 2 * hx + (hy - y);
    default:
        return 4 * hy + 2 * hx + (x + hx);
    }
}

vec3 gfx_vantage_eye(const scenario *s, int v, double walk)
{
    const vantage_def *vp = &s->vantages[v];
    int o = gfx_vantage_platform(s, v);
    if (o < 0)
        return vp->position;
    const obstacle_def *ob = &s->obstacles[o];
    double hx = ob->half.x - VANTAGE_INSET_M, hy = ob->half.y - VANTAGE_INSET_M;
    if (hx <= 0 || hy <= 0)
        return vp->position;
    /* in the top's frame: the edge point nearest the watched area, then `walk` along it */
    double c = cos(-ob->yaw), sn = sin(-ob->yaw);
    double dx = vp->look_at.x - ob->center.x, dy = vp->look_at.y - ob->center.y;
    double lx = c * dx - sn * dy, ly = sn * dx + c * dy;
    double px, py;
    perimeter_point(hx, hy, perimeter_param(hx, hy, lx, ly) + walk, &px, &py);
    double cw = cos(ob->yaw), sw = sin(ob->yaw);
    return v3(ob->center.x + cw * px - sw * py, ob->center.y + sw * px + cw * py,
              ob->center.z + ob->half.z + VANTAGE_EYE_M);
}

gfx_camera gfx_camera_vantage_at(const scenario *s, int v, double walk, vec3 look, double yaw,
                                 double pitch)
{
    vec3 eye = gfx_vantage_eye(s, v, walk);
    vec3 fwd = gfx_v3sub(look, eye);
    if (gfx_v3len(fwd) < 1e-6)
        fwd = v3(1, 0, 0);
    return base_camera(eye, look_offset(fwd, yaw, pitch));
}

vec3 gfx_vantage_look(const scenario *s, int v, const proto_view *view)
{
    const vantage_def *vp = &s->vantages[v];
    if (gfx_vantage_platform(s, v) >= 0 || !view)
        return vp->look_at; /* a raised point watches its landing area */
    /* A person standing on the ground (the eye at most 3 m over the surface below it)
     * turns to watch the load; a high overview (an instructor's, 30 m up) keeps its view. */
    double below = gfx_scene_surface_z(s, vp->position.x, vp->position.y, vp->position.z);
    if (vp->position.z - below > 3.0)
        return vp->look_at;
    int b = gfx_scene_first_load(s);
    if (b < 0 || b >= view->n_bodies)
        return vp->look_at;
    return view->x[b];
}

gfx_camera gfx_camera_hook(const scenario *s, int c, const proto_view *v, double t)
{
    vec3 tip = cl_view_tip(s, v, c, 0, t);
    const crane_def *cd = &s->cranes[c];
    vec3 out = v3(1, 0, 0);
    if (cd->radius_axis >= 0) {
        xform fa = sim_kin_frame_at(s, c, v->q[c], t, cd->radius_axis);
        vec3 d = gfx_v3sub(tip, fa.p);
        d.z = 0;
        if (gfx_v3len(d) > 0.1)
            out = gfx_v3norm(d);
    }
    gfx_camera cam = base_camera(v3(tip.x, tip.y, tip.z - 0.6), v3(0, 0, -1));
    cam.up = out; /* straight down: "up" in the picture is out along the jib */
    cam.fovy_rad = 40 * DEG;
    cam.znear = 0.3;
    return cam;
}

int gfx_signal_vantage(const scenario *s, const char *id)
{
    int first = -1;
    for (int i = 0; i < s->n_vantages; i++) {
        if (strncmp(s->vantages[i].role, "signal", 6) != 0)
            continue;
        if (id && strcmp(s->vantages[i].id, id) == 0)
            return i;
        if (first < 0)
            first = i;
    }
    return first;
}

gfx_camera gfx_camera_signal(const scenario *s, int v, vec3 eye)
{
    const vantage_def *vp = &s->vantages[v];
    double feet = vp->position.z - GFX_FIGURE_EYE;
    vec3 mid = v3(vp->position.x, vp->position.y, feet + 0.5 * GFX_FIGURE_TOP);
    /* the viewer's bearing from the figure; looking down from a tower crane's cab the
     * figure would be foreshortened to a hard hat, so the elevation is kept low */
    vec3 to = gfx_v3sub(eye, mid);
    double horiz = hypot(to.x, to.y);
    double az = horiz > 0.1 ? atan2(to.y, to.x)
                            : atan2(vp->look_at.y - vp->position.y, vp->look_at.x - vp->position.x);
    double el = atan2(to.z, horiz > 0.1 ? horiz : 1.0);
    el = el > GFX_SIGNAL_MAX_EL    ? GFX_SIGNAL_MAX_EL
         : el < -GFX_SIGNAL_MAX_EL ? -GFX_SIGNAL_MAX_EL
                                   : el;
    vec3 dir = v3(cos(el) * cos(az), cos(el) * sin(az), sin(el));
    gfx_camera cam =
        base_camera(gfx_v3add(mid, gfx_v3scale(dir, GFX_SIGNAL_DIST)), gfx_v3scale(dir, -1));
    cam.fovy_rad = 2 * atan(0.5 * GFX_FIGURE_TOP / GFX_SIGNAL_FILL / GFX_SIGNAL_DIST);
    return cam;
}

void gfx_signal_inset_rect(int win_w, int win_h, int hook_shown, int *x, int *y, int *w, int *h)
{
    int hx, hy, hw, hh;
    gfx_hook_inset_rect(win_w, win_h, &hx, &hy, &hw, &hh);
    int ih = win_h / 3 < 270 ? win_h / 3 : 270;
    int iw = ih * 3 / 4;
    *w = iw;
    *h = ih;
    *x = win_w - 12 - iw;
    /* room for the frame's label (22 px above the picture) under the signal banner (12 ..
     * 112) and between the two insets */
    *y = hook_shown ? hy + hh + 34 : hy + 22;
    if (*y + ih > win_h - 120) /* a short window: beside the hook camera instead */
        *x = hx - 20 - iw, *y = hy;
}

void gfx_hook_inset_rect(int win_w, int win_h, int *x, int *y, int *w, int *h)
{
    int iw = win_w / 4 < 360 ? win_w / 4 : 360;
    int ih = iw * 3 / 4;
    if (ih > win_h / 3)
        ih = win_h / 3;
    *w = iw;
    *h = ih;
    *x = win_w - 12 - iw;
    /* Under the banner (12 .. 112) and the lines under it, with the label strip's 22 px above
     * the picture: at y 124 the label overlapped the banner's bottom, and the HORN line,
     * wherever the banner reached over the inset (below 1280 px, and by 12 px at 1280). */
    float below = hud_banner_line_y(win_w, win_h, HUD_BANNER_LINES - 1) + 6;
    *y = (int)below + 22;
}

static gfx_camera base_camera(vec3 eye, vec3 fwd)
{
    gfx_camera c;
    c.eye = eye;
    c.fwd = gfx_v3norm(fwd);
    c.up = v3(0, 0, 1);
    c.fovy_rad = 50 * DEG;
    c.znear = 0.2;
    c.zfar = 3000;
    return c;
}

gfx_camera gfx_camera_vantage(const vantage_def *vp, double yaw, double pitch)
{
    vec3 fwd = gfx_v3sub(vp->look_at, vp->position);
    return base_camera(vp->position, look_offset(fwd, yaw, pitch));
}

static vec3 orbit_eye(vec3 target, double dist, double yaw, double pitch)
{
    double p = clampd(pitch, -10 * DEG, 89 * DEG);
    return gfx_v3add(target, v3(dist * cos(p) * cos(yaw), dist * cos(p) * sin(yaw), dist * sin(p)));
}

gfx_camera gfx_cam_compute(const gfx_cam *cam, const scenario *s, const proto_view *v, double t)
{
    switch (cam->kind) {
    case GFX_CAM_CAB: {
        int ci = cam->index;
        const crane_def *c = &s->cranes[ci];
        vec3 hook = cl_view_hook(s, v, ci, t);
        const part_def *cab = NULL;
        for (int i = 0; i < c->n_parts && !cab; i++)
            if (c->parts[i].kind == PART_CAB)
                cab = &c->parts[i];
        if (!cab) { /* a pendant on the ground, 8 m off the crane's base */
            vec3 base = c->position;
            vec3 eye = v3(base.x - 8.0, base.y - 8.0, s->ground_z + VANTAGE_EYE_M);
            vec3 fwd = gfx_v3sub(hook, eye);
            if (gfx_v3len(fwd) < 0.5)
                fwd = v3(1, 1, 0);
            return base_camera(eye, look_offset(fwd, cam->yaw, cam->pitch));
        }
        xform f = sim_kin_frame_at(s, ci, v->q[ci], t, cab->frame);
        vec3 eye =
            gfx_xapply(&f, v3(cab->center.x, cab->center.y, cab->center.z + 0.3 * cab->half.z));
        vec3 fwd;
        if (cam->look_hook) {
            fwd = gfx_v3sub(hook, eye);
        } else {
            /* through the windshield along the boom: halfway (in angle) between the boom a
             * quarter of the way out from the slew axis and the hook block */
            vec3 tip = cl_view_tip(s, v, ci, 0, t);
            vec3 root = eye;
            if (c->radius_axis >= 0) {
                xform fa = sim_kin_frame_at(s, ci, v->q[ci], t, c->radius_axis);
                root = fa.p;
            }
            vec3 boom = gfx_v3add(root, gfx_v3scale(gfx_v3sub(tip, root), 0.25));
            vec3 to_boom = gfx_v3sub(boom, eye), to_hook = gfx_v3sub(hook, eye);
            if (gfx_v3len(to_boom) < 0.5)
                to_boom = gfx_v3sub(tip, eye);
            if (gfx_v3len(to_boom) < 0.5 || gfx_v3len(to_hook) < 0.5)
                fwd = gfx_v3len(to_hook) >= 0.5 ? to_hook : v3(1, 0, 0);
            else
                fwd = gfx_v3add(gfx_v3norm(to_boom), gfx_v3norm(to_hook));
            if (gfx_v3len(fwd) < 1e-3)
                fwd = to_hook;
            /* no steeper than the windshield lets one look: up at most 30 degrees (the
             * load of a luffing crane stays in the frame), down at most 30 */
            fwd = gfx_v3norm(fwd);
            double el = asin(clampd(fwd.z, -1, 1));
            el = clampd(el, -30 * DEG, 30 * DEG);
            double hl = sqrt(fwd.x * fwd.x + fwd.y * fwd.y);
            if (hl > 1e-9)
                fwd = v3(fwd.x / hl * cos(el), fwd.y / hl * cos(el), sin(el));
        }
        gfx_camera cc = base_camera(eye, look_offset(fwd, cam->yaw, cam->pitch));
        cc.fovy_rad = CAB_FOVY_DEG * DEG;
        cc.znear = 0.1;
        return cc;
    }
    case GFX_CAM_VANTAGE:
        return gfx_camera_vantage_at(s, cam->index, cam->walk, gfx_vantage_look(s, cam->index, v),
                                     cam->yaw, cam->pitch);
    case GFX_CAM_FREE: {
        vec3 eye = orbit_eye(cam->target, cam->dist, cam->yaw, cam->pitch);
        return base_camera(eye, gfx_v3sub(cam->target, eye));
    }
    case GFX_CAM_FOLLOW:
    default: {
        int b = gfx_scene_first_load(s);
        vec3 target = b >= 0 && b < v->n_bodies ? v->x[b] : cl_view_hook(s, v, 0, t);
        vec3 eye = orbit_eye(target, cam->dist, cam->yaw, cam->pitch);
        return base_camera(eye, gfx_v3sub(target, eye));
    }
    }
}
