/*
 * gfx_math.c: the little linear algebra the renderer and the render tests share: 4x4
 * column-major matrices, the view-projection of a camera, projecting a world point to a
 * pixel. Pure functions; the tests call gfx_camera_viewproj() with the same camera
 * parameters the client used, so "the load is drawn where the math says" is checkable.
 */
#include "gfx_local.h"

#include <math.h>

vec3 gfx_v3add(vec3 a, vec3 b)
{
    return v3(a.x + b.x, a.y + b.y, a.z + b.z);
}
vec3 gfx_v3sub(vec3 a, vec3 b)
{
    return v3(a.x - b.x, a.y - b.y, a.z - b.z);
}
vec3 gfx_v3scale(vec3 a, double s)
{
    return v3(a.x * s, a.y * s, a.z * s);
}
double gfx_v3dot(vec3 a, vec3 b)
{
    return a.x * b.x + a.y * b.y + a.z * b.z;
}
double gfx_v3len(vec3 a)
{
    return sqrt(gfx_v3dot(a, a));
}

vec3 gfx_v3cross(vec3 a, vec3 b)
{
    return v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}

vec3 gfx_v3norm(vec3 a)
{
    double l = gfx_v3len(a);
    return l > 1e-12 ? gfx_v3scale(a, 1.0 / l) : v3(0, 0, 1);
}

vec3 gfx_xapply(const xform *f, vec3 p)
{
    return v3(f->r[0] * p.x + f->r[1] * p.y + f->r[2] * p.z + f->p.x,
              f->r[3] * p.x + f->r[4] * p.y + f->r[5] * p.z + f->p.y,
              f->r[6] * p.x + f->r[7] * p.y + f->r[8] * p.z + f->p.z);
}

void gfx_quat_to_r9(quat q, double r[9])
{
    double n = sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    if (n < 1e-12) {
        q.w = 1;
        q.x = q.y = q.z = 0;
        n = 1;
    }
    double w = q.w / n, x = q.x / n, y = q.y / n, z = q.z / n;
    r[0] = 1 - 2 * (y * y + z * z);
    r[1] = 2 * (x * y - w * z);
    r[2] = 2 * (x * z + w * y);
    r[3] = 2 * (x * y + w * z);
    r[4] = 1 - 2 * (x * x + z * z);
    r[5] = 2 * (y * z - w * x);
    r[6] = 2 * (x * z - w * y);
    r[7] = 2 * (y * z + w * x);
    r[8] = 1 - 2 * (x * x + y * y);
}

gfx_mat4 gfx_mat4_identity(void)
{
    gfx_mat4 m = {{0}};
    m.m[0] = m.m[5] = m.m[10] = m.m[15] = 1.0f;
    return m;
}

gfx_mat4 gfx_mat4_mul(const gfx_mat4 *a, const gfx_mat4 *b)
{
    gfx_mat4 r;
    for (int c = 0; c < 4; c++)
        for (int row = 0; row < 4; row++) {
            double s = 0;
            for (int k = 0; k < 4; k++)
                s += (double)a->m[k * 4 + row] * (double)b->m[c * 4 + k];
            r.m[c * 4 + row] = (float)s;
        }
    return r;
}

gfx_mat4 gfx_mat4_perspective(double fovy_rad, double aspect, double znear, double zfar)
{
    gfx_mat4 m = {{0}};
    double f = 1.0 / tan(fovy_rad * 0.5);
    m.m[0] = (float)(f / aspect);
    m.m[5] = (float)f;
    m.m[10] = (float)((zfar + znear) / (znear - zfar));
    m.m[11] = -1.0f;
    m.m[14] = (float)(2.0 * zfar * znear / (znear - zfar));
    return m;
}

gfx_mat4 gfx_mat4_ortho(double l, double r, double b, double t, double n, double f)
{
    gfx_mat4 m = gfx_mat4_identity();
    m.m[0] = (float)(2.0 / (r - l));
    m.m[5] = (float)(2.0 / (t - b));
    m.m[10] = (float)(-2.0 / (f - n));
    m.m[12] = (float)(-(r + l) / (r - l));
    m.m[13] = (float)(-(t + b) / (t - b));
    m.m[14] = (float)(-(f + n) / (f - n));
    return m;
}

gfx_mat4 gfx_mat4_look(vec3 eye, vec3 fwd, vec3 up)
{
    vec3 f = gfx_v3norm(fwd);
    vec3 s = gfx_v3cross(f, up);
    if (gfx_v3len(s) < 1e-6) /* looking straight up or down */
        s = gfx_v3cross(f, v3(0, 1, 0));
    s = gfx_v3norm(s);
    vec3 u = gfx_v3cross(s, f);
    gfx_mat4 m = gfx_mat4_identity();
    m.m[0] = (float)s.x;
    m.m[4] = (float)s.y;
    m.m[8] = (float)s.z;
    m.m[1] = (float)u.x;
    m.m[5] = (float)u.y;
    m.m[9] = (float)u.z;
    m.m[2] = (float)-f.x;
    m.m[6] = (float)-f.y;
    m.m[10] = (float)-f.z;
    m.m[12] = (float)-gfx_v3dot(s, eye);
    m.m[13] = (float)-gfx_v3dot(u, eye);
    m.m[14] = (float)gfx_v3dot(f, eye);
    return m;
}

gfx_mat4 gfx_mat4_box(const double *r9, vec3 c, vec3 h)
{
    static const double ident[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    const double *r = r9 ? r9 : ident;
    gfx_mat4 m = gfx_mat4_identity();
    double hs[3] = {h.x, h.y, h.z};
    for (int col = 0; col < 3; col++)
        for (int row = 0; row < 3; row++)
            m.m[col * 4 + row] = (float)(r[row * 3 + col] * hs[col]);
    m.m[12] = (float)c.x;
    m.m[13] = (float)c.y;
    m.m[14] = (float)c.z;
    return m;
}

gfx_mat4 gfx_camera_viewproj(const gfx_camera *c, double aspect)
{
    gfx_mat4 p = gfx_mat4_perspective(c->fovy_rad, aspect > 0 ? aspect : 1.0, c->znear, c->zfar);
    gfx_mat4 v = gfx_mat4_look(c->eye, c->fwd, c->up);
    return gfx_mat4_mul(&p, &v);
}

int gfx_project(const gfx_mat4 *vp, vec3 p, int w, int h, double *px, double *py)
{
    const float *m = vp->m;
    double cx = m[0] * p.x + m[4] * p.y + m[8] * p.z + m[12];
    double cy = m[1] * p.x + m[5] * p.y + m[9] * p.z + m[13];
    double cw = m[3] * p.x + m[7] * p.y + m[11] * p.z + m[15];
    if (cw <= 1e-9)
        return 0;
    double nx = cx / cw, ny = cy / cw;
    *px = (nx * 0.5 + 0.5) * w;
    *py = (1.0 - (ny * 0.5 + 0.5)) * h;
    return *px >= 0 && *px < w && *py >= 0 && *py < h;
}
