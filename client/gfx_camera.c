/*
 * gfx_camera.c: the cameras a scenario offers, and where each one is for a view.
 *   cab       the operator's seat: the crane's cab part (it moves with the slewing part),
 *             else the origin of the first revolute axis's frame, looking at the hook
 *   VANTAGE   every scenario vantage point by id, looking at its look_at (free look adds
 *             yaw and pitch offsets)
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
        vec3 eye;
        int found = 0;
        for (int i = 0; i < c->n_parts; i++)
            if (c->parts[i].kind == PART_CAB) {
                const part_def *p = &c->parts[i];
                xform f = sim_kin_frame_at(s, ci, v->q[ci], t, p->frame);
                eye = gfx_xapply(&f, v3(p->center.x, p->center.y, p->center.z + 0.3 * p->half.z));
                found = 1;
                break;
            }
        if (!found) {
            int k = -1;
            for (int i = 0; i < c->n_axes; i++)
                if (c->axes[i].kind == AXIS_REVOLUTE) {
                    k = i;
                    break;
                }
            xform f = sim_kin_frame_at(s, ci, v->q[ci], t, k);
            eye = gfx_xapply(&f, v3(0, 0, 2.0));
        }
        vec3 hook = cl_view_hook(s, v, ci, t);
        vec3 fwd = gfx_v3sub(hook, eye);
        if (gfx_v3len(fwd) < 0.5)
            fwd = v3(1, 0, -0.3);
        return base_camera(eye, look_offset(fwd, cam->yaw, cam->pitch));
    }
    case GFX_CAM_VANTAGE:
        return gfx_camera_vantage(&s->vantages[cam->index], cam->yaw, cam->pitch);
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
