/*
 * gfx_gl.c: the renderer, and the only file that calls OpenGL (3.3 core, through libepoxy).
 * Three passes per frame:
 *   1. shadow map: the depth of every box seen from the sun (orthographic, fitted to the
 *      site's bounds), 2048 x 2048;
 *   2. scene: every box instance from one unit-cube mesh, Lambert-lit by the sun with a
 *      hemispheric ambient, shadowed with 3 x 3 PCF; the ground instance draws a 1 m /
 *      5 m / 10 m grid so distances can be read off it;
 *   3. the 2D batch (HUD) in window pixels with the font atlas.
 * All buffers are created once; a frame uploads the instances and the batch with
 * glBufferSubData, so nothing allocates while drawing.
 */
#include "gfx_local.h"

#include <epoxy/gl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SHADOW_SIZE 1024

struct gfx_renderer {
    GLuint prog, prog_shadow, prog_hud;
    GLuint vao, vbo_cube, vbo_inst;
    GLuint vao_hud, vbo_hud;
    GLuint shadow_fbo, shadow_tex;
    GLuint atlas;
    GLint u_vp, u_light, u_sun, u_shadow, u_eye;
    GLint us_light;
    GLint uh_screen, uh_atlas;
    char info[256];
};

static const char *box_vs =
    "#version 330 core\n"
    "layout(location=0) in vec3 a_pos;\n"
    "layout(location=1) in vec3 a_nrm;\n"
    "layout(location=2) in vec4 i_m0;\n"
    "layout(location=3) in vec4 i_m1;\n"
    "layout(location=4) in vec4 i_m2;\n"
    "layout(location=5) in vec4 i_m3;\n"
    "layout(location=6) in vec4 i_col;\n"
    "uniform mat4 u_vp;\n"
    "uniform mat4 u_light;\n"
    "out vec3 v_wpos;\n"
    "out vec3 v_nrm;\n"
    "out vec4 v_col;\n"
    "out vec4 v_lpos;\n"
    "void main() {\n"
    "  mat4 M = mat4(i_m0, i_m1, i_m2, i_m3);\n"
    "  vec4 wp = M * vec4(a_pos, 1.0);\n"
    "  vec3 s2 = vec3(dot(i_m0.xyz, i_m0.xyz), dot(i_m1.xyz, i_m1.xyz), dot(i_m2.xyz, i_m2.xyz));\n"
    "  v_nrm = normalize(mat3(M) * (a_nrm / max(s2, vec3(1e-12))));\n"
    "  v_wpos = wp.xyz;\n"
    "  v_col = i_col;\n"
    "  v_lpos = u_light * wp;\n"
    "  gl_Position = u_vp * wp;\n"
    "}\n";

static const char *box_fs =
    "#version 330 core\n"
    "in vec3 v_wpos;\n"
    "in vec3 v_nrm;\n"
    "in vec4 v_col;\n"
    "in vec4 v_lpos;\n"
    "uniform vec3 u_sun;\n" /* direction towards the sun */
    "uniform vec3 u_eye;\n"
    "uniform sampler2DShadow u_shadow;\n"
    "out vec4 o_col;\n"
    "float grid(vec2 p, float step, float width) {\n"
    "  vec2 g = abs(fract(p / step - 0.5) - 0.5) * step;\n"
    "  vec2 fw = fwidth(p);\n"
    "  vec2 l = 1.0 - smoothstep(vec2(width) * 0.5, vec2(width) * 0.5 + fw * 1.5, g);\n"
    "  float fade = 1.0 - smoothstep(step * 0.15, step * 0.4, max(fw.x, fw.y));\n"
    "  return max(l.x, l.y) * fade;\n"
    "}\n"
    "void main() {\n"
    "  vec3 n = normalize(v_nrm);\n"
    "  vec3 base = v_col.rgb;\n"
    "  if (v_col.a > 1.5) {\n"
    "    float g1 = grid(v_wpos.xy, 1.0, 0.03);\n"
    "    float g5 = grid(v_wpos.xy, 5.0, 0.06);\n"
    "    float g10 = grid(v_wpos.xy, 10.0, 0.12);\n"
    "    base = mix(base, vec3(0.30, 0.32, 0.27), g1 * 0.6);\n"
    "    base = mix(base, vec3(0.24, 0.26, 0.22), g5 * 0.8);\n"
    "    base = mix(base, vec3(0.92, 0.92, 0.88), g10 * 0.85);\n"
    "  }\n"
    "  vec3 lp = v_lpos.xyz / v_lpos.w * 0.5 + 0.5;\n"
    "  float lit = 1.0;\n"
    "  if (lp.x > 0.0 && lp.x < 1.0 && lp.y > 0.0 && lp.y < 1.0 && lp.z < 1.0) {\n"
    "    float bias = 0.0015;\n"
    "    vec2 ts = vec2(1.0 / float(textureSize(u_shadow, 0).x));\n"
    "    float s = texture(u_shadow, vec3(lp.xy + vec2(-0.5, -0.5) * ts, lp.z - bias));\n"
    "    s += texture(u_shadow, vec3(lp.xy + vec2(0.5, 0.5) * ts, lp.z - bias));\n"
    "    lit = s * 0.5;\n"
    "  }\n"
    "  float diff = max(dot(n, u_sun), 0.0) * lit;\n"
    "  float hemi = 0.5 + 0.5 * n.z;\n"
    "  vec3 c = base * (0.38 + 0.17 * hemi + 0.55 * diff);\n"
    "  float d = length(v_wpos - u_eye);\n"
    "  float fog = 1.0 - exp(-d * 0.0012);\n"
    "  c = mix(c, vec3(0.66, 0.77, 0.90), clamp(fog, 0.0, 0.8));\n"
    "  o_col = vec4(c, 1.0);\n"
    "}\n";

static const char *shadow_vs =
    "#version 330 core\n"
    "layout(location=0) in vec3 a_pos;\n"
    "layout(location=2) in vec4 i_m0;\n"
    "layout(location=3) in vec4 i_m1;\n"
    "layout(location=4) in vec4 i_m2;\n"
    "layout(location=5) in vec4 i_m3;\n"
    "layout(location=6) in vec4 i_col;\n"
    "uniform mat4 u_light;\n"
    "void main() {\n"
    "  if (i_col.a > 1.5) { gl_Position = vec4(2.0, 2.0, 2.0, 1.0); return; }\n"
    "  gl_Position = u_light * (mat4(i_m0, i_m1, i_m2, i_m3) * vec4(a_pos, 1.0));\n"
    "}\n";

static const char *shadow_fs = "#version 330 core\n"
                               "void main() { }\n";

static const char *hud_vs = "#version 330 core\n"
                            "layout(location=0) in vec2 a_pos;\n"
                            "layout(location=1) in vec2 a_uv;\n"
                            "layout(location=2) in vec4 a_col;\n"
                            "uniform vec2 u_screen;\n"
                            "out vec2 v_uv;\n"
                            "out vec4 v_col;\n"
                            "void main() {\n"
                            "  v_uv = a_uv; v_col = a_col;\n"
                            "  gl_Position = vec4(a_pos.x / u_screen.x * 2.0 - 1.0, 1.0 - a_pos.y "
                            "/ u_screen.y * 2.0, 0.0, 1.0);\n"
                            "}\n";

static const char *hud_fs =
    "#version 330 core\n"
    "in vec2 v_uv;\n"
    "in vec4 v_col;\n"
    "uniform sampler2D u_atlas;\n"
    "out vec4 o_col;\n"
    "void main() { o_col = vec4(v_col.rgb, v_col.a * texture(u_atlas, v_uv).r); }\n";

static GLuint compile(GLenum type, const char *src, char *err, size_t errlen)
{
    GLuint s = glCreateShader(type);
    glShaderSource(s, 1, &src, NULL);
    glCompileShader(s);
    GLint ok = 0;
    glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        char log[1024];
        glGetShaderInfoLog(s, sizeof log, NULL, log);
        snprintf(err, errlen, "shader compile failed: %s", log);
        glDeleteShader(s);
        return 0;
    }
    return s;
}

static GLuint link(const char *vs, const char *fs, char *err, size_t errlen)
{
    GLuint v = compile(GL_VERTEX_SHADER, vs, err, errlen);
    if (!v)
        return 0;
    GLuint f = compile(GL_FRAGMENT_SHADER, fs, err, errlen);
    if (!f) {
        glDeleteShader(v);
        return 0;
    }
    GLuint p = glCreateProgram();
    glAttachShader(p, v);
    glAttachShader(p, f);
    glLinkProgram(p);
    glDeleteShader(v);
    glDeleteShader(f);
    GLint ok = 0;
    glGetProgramiv(p, GL_LINK_STATUS, &ok);
    if (!ok) {
        char log[1024];
        glGetProgramInfoLog(p, sizeof log, NULL, log);
        snprintf(err, errlen, "shader link failed: %s", log);
        glDeleteProgram(p);
        return 0;
    }
    return p;
}

static void cube_vertices(float *out)
{
    /* 6 faces x 2 triangles x 3 vertices x (pos, normal) */
    static const float n[6][3] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                  {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
    int k = 0;
    for (int f = 0; f < 6; f++) {
        int ax = f / 2;
        float sgn = n[f][ax];
        int u = (ax + 1) % 3, v = (ax + 2) % 3;
        float c[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
        int idx[6] = {0, 1, 2, 0, 2, 3};
        if (sgn < 0) { /* keep counter-clockwise winding seen from outside */
            idx[1] = 2, idx[2] = 1, idx[4] = 3, idx[5] = 2;
        }
        for (int i = 0; i < 6; i++) {
            float p[3];
            p[ax] = sgn;
            p[u] = c[idx[i]][0];
            p[v] = c[idx[i]][1];
            out[k++] = p[0];
            out[k++] = p[1];
            out[k++] = p[2];
            out[k++] = n[f][0];
            out[k++] = n[f][1];
            out[k++] = n[f][2];
        }
    }
}

gfx_renderer *gfx_renderer_create(const hud_font *font, char *err, size_t errlen)
{
    gfx_renderer *r = calloc(1, sizeof *r);
    if (!r) {
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    GLint samples = 0;
    glGetIntegerv(GL_SAMPLES, &samples);
    snprintf(r->info, sizeof r->info, "%s, OpenGL %s, %d x MSAA",
             (const char *)glGetString(GL_RENDERER), (const char *)glGetString(GL_VERSION),
             (int)samples);
    if (!(r->prog = link(box_vs, box_fs, err, errlen)) ||
        !(r->prog_shadow = link(shadow_vs, shadow_fs, err, errlen)) ||
        !(r->prog_hud = link(hud_vs, hud_fs, err, errlen))) {
        gfx_renderer_destroy(r);
        return NULL;
    }
    r->u_vp = glGetUniformLocation(r->prog, "u_vp");
    r->u_light = glGetUniformLocation(r->prog, "u_light");
    r->u_sun = glGetUniformLocation(r->prog, "u_sun");
    r->u_eye = glGetUniformLocation(r->prog, "u_eye");
    r->u_shadow = glGetUniformLocation(r->prog, "u_shadow");
    r->us_light = glGetUniformLocation(r->prog_shadow, "u_light");
    r->uh_screen = glGetUniformLocation(r->prog_hud, "u_screen");
    r->uh_atlas = glGetUniformLocation(r->prog_hud, "u_atlas");

    float cube[36 * 6];
    cube_vertices(cube);
    glGenVertexArrays(1, &r->vao);
    glBindVertexArray(r->vao);
    glGenBuffers(1, &r->vbo_cube);
    glBindBuffer(GL_ARRAY_BUFFER, r->vbo_cube);
    glBufferData(GL_ARRAY_BUFFER, sizeof cube, cube, GL_STATIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), (void *)0);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), (void *)(3 * sizeof(float)));
    glGenBuffers(1, &r->vbo_inst);
    glBindBuffer(GL_ARRAY_BUFFER, r->vbo_inst);
    glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)(GFX_MAX_INST * sizeof(gfx_inst)), NULL,
                 GL_DYNAMIC_DRAW);
    for (int i = 0; i < 5; i++) {
        glEnableVertexAttribArray((GLuint)(2 + i));
        glVertexAttribPointer((GLuint)(2 + i), 4, GL_FLOAT, GL_FALSE, sizeof(gfx_inst),
                              (void *)(size_t)(i * 4 * sizeof(float)));
        glVertexAttribDivisor((GLuint)(2 + i), 1);
    }

    glGenVertexArrays(1, &r->vao_hud);
    glBindVertexArray(r->vao_hud);
    glGenBuffers(1, &r->vbo_hud);
    glBindBuffer(GL_ARRAY_BUFFER, r->vbo_hud);
    glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)(HUD_MAX_VERTS * sizeof(hud_vert)), NULL,
                 GL_DYNAMIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, sizeof(hud_vert), (void *)0);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, sizeof(hud_vert), (void *)(2 * sizeof(float)));
    glEnableVertexAttribArray(2);
    glVertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, sizeof(hud_vert), (void *)(4 * sizeof(float)));
    glBindVertexArray(0);

    glGenTextures(1, &r->shadow_tex);
    glBindTexture(GL_TEXTURE_2D, r->shadow_tex);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_DEPTH_COMPONENT24, SHADOW_SIZE, SHADOW_SIZE, 0,
                 GL_DEPTH_COMPONENT, GL_FLOAT, NULL);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_MODE, GL_COMPARE_REF_TO_TEXTURE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_FUNC, GL_LEQUAL);
    glGenFramebuffers(1, &r->shadow_fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, r->shadow_fbo);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, r->shadow_tex, 0);
    glDrawBuffer(GL_NONE);
    glReadBuffer(GL_NONE);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
        snprintf(err, errlen, "shadow framebuffer incomplete");
        glBindFramebuffer(GL_FRAMEBUFFER, 0);
        gfx_renderer_destroy(r);
        return NULL;
    }
    glBindFramebuffer(GL_FRAMEBUFFER, 0);

    glGenTextures(1, &r->atlas);
    glBindTexture(GL_TEXTURE_2D, r->atlas);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    if (font && font->atlas)
        glTexImage2D(GL_TEXTURE_2D, 0, GL_R8, HUD_ATLAS_W, HUD_ATLAS_H, 0, GL_RED, GL_UNSIGNED_BYTE,
                     font->atlas);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glBindTexture(GL_TEXTURE_2D, 0);
    return r;
}

void gfx_renderer_destroy(gfx_renderer *r)
{
    if (!r)
        return;
    if (r->prog)
        glDeleteProgram(r->prog);
    if (r->prog_shadow)
        glDeleteProgram(r->prog_shadow);
    if (r->prog_hud)
        glDeleteProgram(r->prog_hud);
    if (r->vbo_cube)
        glDeleteBuffers(1, &r->vbo_cube);
    if (r->vbo_inst)
        glDeleteBuffers(1, &r->vbo_inst);
    if (r->vbo_hud)
        glDeleteBuffers(1, &r->vbo_hud);
    if (r->vao)
        glDeleteVertexArrays(1, &r->vao);
    if (r->vao_hud)
        glDeleteVertexArrays(1, &r->vao_hud);
    if (r->shadow_fbo)
        glDeleteFramebuffers(1, &r->shadow_fbo);
    if (r->shadow_tex)
        glDeleteTextures(1, &r->shadow_tex);
    if (r->atlas)
        glDeleteTextures(1, &r->atlas);
    free(r);
}

const char *gfx_renderer_info(const gfx_renderer *r)
{
    return r->info;
}

void gfx_renderer_draw(gfx_renderer *r, const gfx_scene *sc, const gfx_camera *cam, int fb_w,
                       int fb_h, const hud_batch *b, int win_w, int win_h)
{
    vec3 sun = gfx_v3norm(v3(0.35, 0.25, 0.90)); /* towards the sun */
    vec3 lo = sc->bounds_lo, hi = sc->bounds_hi;
    vec3 centre = gfx_v3scale(gfx_v3add(lo, hi), 0.5);
    double rad = 0.5 * gfx_v3len(gfx_v3sub(hi, lo)) + 5;
    gfx_mat4 lview = gfx_mat4_look(gfx_v3add(centre, gfx_v3scale(sun, rad * 2)),
                                   gfx_v3scale(sun, -1), v3(0, 0, 1));
    gfx_mat4 lproj = gfx_mat4_ortho(-rad, rad, -rad, rad, 0.1, rad * 4);
    gfx_mat4 light = gfx_mat4_mul(&lproj, &lview);

    glBindVertexArray(r->vao);
    glBindBuffer(GL_ARRAY_BUFFER, r->vbo_inst);
    glBufferSubData(GL_ARRAY_BUFFER, 0, (GLsizeiptr)((size_t)sc->n * sizeof(gfx_inst)), sc->inst);

    /* 1. shadow map */
    glBindFramebuffer(GL_FRAMEBUFFER, r->shadow_fbo);
    glViewport(0, 0, SHADOW_SIZE, SHADOW_SIZE);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glClear(GL_DEPTH_BUFFER_BIT);
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(1.5f, 2.0f);
    glUseProgram(r->prog_shadow);
    glUniformMatrix4fv(r->us_light, 1, GL_FALSE, light.m);
    glDrawArraysInstanced(GL_TRIANGLES, 0, 36, sc->n);
    glDisable(GL_POLYGON_OFFSET_FILL);

    /* 2. scene */
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    glViewport(0, 0, fb_w, fb_h);
    glEnable(GL_MULTISAMPLE);
    glClearColor(0.62f, 0.75f, 0.90f, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glEnable(GL_CULL_FACE);
    glCullFace(GL_BACK);
    glUseProgram(r->prog);
    gfx_mat4 vp = gfx_camera_viewproj(cam, fb_h > 0 ? (double)fb_w / fb_h : 1.0);
    glUniformMatrix4fv(r->u_vp, 1, GL_FALSE, vp.m);
    glUniformMatrix4fv(r->u_light, 1, GL_FALSE, light.m);
    glUniform3f(r->u_sun, (float)sun.x, (float)sun.y, (float)sun.z);
    glUniform3f(r->u_eye, (float)cam->eye.x, (float)cam->eye.y, (float)cam->eye.z);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, r->shadow_tex);
    glUniform1i(r->u_shadow, 0);
    glDrawArraysInstanced(GL_TRIANGLES, 0, 36, sc->n);
    glDisable(GL_CULL_FACE);

    /* 3. HUD */
    if (b && b->n > 0) {
        glDisable(GL_DEPTH_TEST);
        glEnable(GL_BLEND);
        glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
        glUseProgram(r->prog_hud);
        glUniform2f(r->uh_screen, (float)win_w, (float)win_h);
        glBindTexture(GL_TEXTURE_2D, r->atlas);
        glUniform1i(r->uh_atlas, 0);
        glBindVertexArray(r->vao_hud);
        glBindBuffer(GL_ARRAY_BUFFER, r->vbo_hud);
        glBufferSubData(GL_ARRAY_BUFFER, 0, (GLsizeiptr)((size_t)b->n * sizeof(hud_vert)), b->v);
        glDrawArrays(GL_TRIANGLES, 0, b->n);
        glDisable(GL_BLEND);
        glEnable(GL_DEPTH_TEST);
    }
    glBindVertexArray(0);
}

void gfx_renderer_read(gfx_renderer *r, int w, int h, uint8_t *rgb)
{
    (void)r;
    glFinish();
    glReadBuffer(GL_BACK);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, w, h, GL_RGB, GL_UNSIGNED_BYTE, rgb);
}
