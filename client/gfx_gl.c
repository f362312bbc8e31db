/*
 * gfx_gl.c: the renderer, and the only file that calls OpenGL (3.3 core, through libepoxy).
 * A frame, in this order (docs/client.md, "Rendering cost", says why each step is cheap):
 *   0. the HUD's opaque panel backgrounds, at the near plane, so that the scene behind them
 *      fails the depth test instead of being shaded;
 *   1. boxes: every box instance from one unit-cube mesh, back faces culled, lit per vertex
 *      (Lambert from the sun plus a hemispheric ambient, and distance fog), so the fragment
 *      shader only writes a colour;
 *   2. the ground: a disc of rings around the camera behind them (depth-tested, not writing
 *      depth); fog, pixel footprint and the grid's fades per vertex, and its fragment shader
 *      draws the 1 m / 5 m / 10 m grid with a few arithmetic operations;
 *   3. shadows: every box flattened onto the ground plane along the sun (a planar projected
 *      shadow), blended dark; the stencil lets each pixel darken once where shadows overlap;
 *   4. the 2D overlay (HUD texts, bars, banners) in window pixels with the font atlas.
 * With multisampling on (--msaa N, or by default on a hardware renderer) steps 1-3 draw into
 * a multisampled framebuffer object that is resolved into the window before the HUD; the
 * window itself never has a multisampled visual (creating one costs 0.2 s under llvmpipe).
 * All buffers are created once; a frame uploads the instances and the batch with
 * glBufferSubData, so nothing allocates while drawing (the multisampled buffers are
 * re-allocated only when the window size changes).
 */
#include "gfx_local.h"

#include <epoxy/gl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define GROUND_RADIUS 3000.0 /* the ground disc around the camera */
/* 9 rings of 12 vertices, radii growing by 2.7 from 1 m: every triangle edge on screen costs
 * llvmpipe a strip of partly covered pixel blocks, shaded for both triangles; the 21 x 32
 * disc this replaces cost 5-9 % more per frame, and the image differs by 0.3-2 levels of 255
 * on average, at the edges of the grid's lines (docs/client.md) */
#define GROUND_RINGS 9
#define GROUND_SEGS 12
#define GROUND_GROWTH 2.7
#define SHADOW_ALPHA 0.475f
#define HUD_VBO_VERTS (HUD_MAX_VERTS + 6 * HUD_MAX_BACKDROPS)

/* Sky and fog colour, and the fog density (per metre). */
#define FOG_RGB 0.66, 0.77, 0.90
#define FOG_DENSITY "0.0012"

/* Each set of grid lines is weighted by 2 - m k (m: metres of ground per pixel, k below),
 * clamped to [0, 1]: full up to m = 1 / k, where its lines are 8 pixels apart, and gone at
 * m = 2 / k, 4 pixels apart. */
#define GRID_FADE_5 "1.6"
#define GRID_FADE_1 "8.0"
#define GRID_FADE_10 "0.8"

struct gfx_renderer {
    GLuint prog_box, prog_ground, prog_shadow, prog_hud, prog_solid, prog_shadow_clip;
    GLuint prog_shadow_wall;
    GLuint vao, vbo_cube, vbo_inst;
    GLuint vao_ground, vbo_ground;
    GLuint vao_hud, vbo_hud;
    GLuint atlas;
    GLint ub_vp, ub_sun, ub_pix, ub_eye;
    GLint ug_vp, ug_z, ug_base, ug_light, ug_grid, ug_eye, ug_pix;
    GLuint ibo_ground;
    int n_ground_idx;
    GLint us_vp, us_sun, us_z, us_alpha;
    GLint uc_vp, uc_sun, uc_z, uc_alpha, uc_rect, uc_cs;
    GLint uw_vp, uw_sun, uw_n, uw_d, uw_c, uw_e1, uw_e2, uw_alpha, uw_rect, uw_cs;
    GLint uh_screen, uh_atlas, uh_z;
    GLint uq_screen, uq_z;
    /* multisampled scene target (samples > 0) */
    int samples;
    GLuint ms_fbo, ms_color, ms_depth;
    int ms_w, ms_h;
    char info[320];
};

/* A number of the C side as GLSL source. */
#define GFX_STR_(x) #x
#define GFX_STR(x) GFX_STR_(x)
#define LINE_MIN_PX GFX_STR(GFX_LINE_MIN_PX) /* as GLSL source */

/* The fog shared by the shaders, as GLSL source: a function of the view depth d (the clip
 * w, free in every shader) that follows 1 - exp(-k d) (the first three terms of exp in the
 * denominator), capped at 0.8. Per pixel on the ground it costs a quarter of exp() of the
 * Euclidean distance under llvmpipe, and the haze looks the same. */
#define GLSL_FOG                                                                                   \
    "float fog_of(float d) { float x = d * " FOG_DENSITY "; "                                      \
    "return min(0.8, 1.0 - 1.0 / (1.0 + x * (1.0 + 0.5 * x))); }\n"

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
    "uniform vec3 u_sun;\n"  /* direction towards the sun */
    "uniform float u_pix;\n" /* a pixel's angle: metres per pixel per metre of view depth */
    "uniform vec3 u_eye;\n"
    "out vec3 v_col;\n" GLSL_FOG "void main() {\n"
    "  mat4 M = mat4(i_m0, i_m1, i_m2, i_m3);\n"
    "  vec4 wp = M * vec4(a_pos, 1.0);\n"
    /* a line (rope, plumb line): its section at least GFX_LINE_MIN_PX pixels at this depth,
     * less as it turns towards the eye (seen end-on it is its section, and stays so) */
    "  if (i_col.a > 1.5) {\n"
    "    float hw = length(i_m0.xyz);\n"
    "    float side = length(cross(normalize(i_m2.xyz), normalize(wp.xyz - u_eye)));\n"
    "    float need = 0.5 * " LINE_MIN_PX " * u_pix * max((u_vp * wp).w, 0.0) * side;\n"
    "    if (hw < need) wp = M * vec4(a_pos.xy * (need / max(hw, 1e-6)), a_pos.z, 1.0);\n"
    "  }\n"
    /* the model matrix is rotation * scale: normals go through rotation * scale^-1 */
    "  vec3 s2 = vec3(dot(i_m0.xyz, i_m0.xyz), dot(i_m1.xyz, i_m1.xyz), dot(i_m2.xyz, i_m2.xyz));\n"
    "  vec3 n = normalize(mat3(M) * (a_nrm / max(s2, vec3(1e-12))));\n"
    "  float diff = max(dot(n, u_sun), 0.0);\n"
    "  float hemi = 0.5 + 0.5 * n.z;\n"
    "  vec3 c = i_col.rgb * (0.38 + 0.17 * hemi + 0.55 * diff);\n"
    "  gl_Position = u_vp * wp;\n"
    "  v_col = mix(c, vec3(FOG), fog_of(gl_Position.w));\n"
    "}\n";

static const char *box_fs = "#version 330 core\n"
                            "in vec3 v_col;\n"
                            "out vec4 o_col;\n"
                            "void main() { o_col = vec4(v_col, 1.0); }\n";

/* The ground is a disc of rings around the point under the camera (a_off: offset from it),
 * finer near the centre, so that what changes slowly across the ground is computed per
 * vertex and interpolated: the fog; the ground's footprint of one pixel along x and y (the
 * view depth times the pixel's angle u_pix, stretched by the grazing angle along the
 * direction away from the camera), here as its inverse v_ifw (pixels per metre); and from
 * the footprint m (metres per pixel) the weight of each set of grid lines, v_fade (5 m,
 * 1 m, 10 m): full while its lines are 8 pixels apart or more, none at 4 (no moire
 * towards the horizon). The grid then needs no screen-space derivatives and no branches
 * (llvmpipe runs both sides of a branch for a block of pixels anyway). */
static const char *ground_vs =
    "#version 330 core\n"
    "layout(location=0) in vec2 a_off;\n"
    "uniform mat4 u_vp;\n"
    "uniform float u_z;\n"
    "uniform vec3 u_eye;\n"
    "uniform float u_pix;\n"
    "uniform float u_grid;\n" /* 1: the grid, 0: none */
    "out vec2 v_xy;\n"
    "out vec2 v_ifw;\n"
    "out vec3 v_fade;\n"
    "out float v_fog;\n" GLSL_FOG "void main() {\n"
    "  v_xy = u_eye.xy + a_off;\n"
    "  gl_Position = u_vp * vec4(v_xy, u_z, 1.0);\n"
    "  float h = max(u_eye.z - u_z, 0.05);\n"
    "  float hd = length(a_off);\n"
    "  vec2 u = hd > 1e-4 ? a_off / hd : vec2(0.7071);\n"
    "  float s = sqrt(hd * hd + h * h) / h;\n"
    "  vec2 fw = max(gl_Position.w * u_pix * (abs(u.yx) + abs(u) * s), vec2(1e-6));\n"
    "  float m = max(fw.x, fw.y);\n"
    "  v_ifw = 1.0 / fw;\n"
    "  v_fade = u_grid * vec3(0.34, 0.17, 0.85) *\n"
    "           clamp(2.0 - m * vec3(" GRID_FADE_5 ", " GRID_FADE_1 ", " GRID_FADE_10
    "), 0.0, 1.0);\n"
    "  v_fog = fog_of(gl_Position.w);\n"
    "}\n";

/* The grid: lines every 1 m (thin, darker), 5 m (darker still) and 10 m (light), each set
 * the distance to its nearest line against the line's half width, with a one-pixel ramp
 * (anti-aliased without multisampling). One lattice gives both the 10 m and the 5 m
 * distances. The dark lines are the ground's colour scaled (k), the light ones a mix.
 * Under llvmpipe this costs less than sampling a mip-mapped grid texture (docs/client.md,
 * "Rendering cost"). */
static const char *ground_fs =
    "#version 330 core\n"
    "in vec2 v_xy;\n"
    "in vec2 v_ifw;\n"
    "in vec3 v_fade;\n"
    "in float v_fog;\n"
    "uniform vec3 u_base;\n"  /* ground colour, lit */
    "uniform vec3 u_light;\n" /* 10 m line colour, lit */
    "out vec4 o_col;\n"
    "float cover(vec2 d, float halfw) {\n"
    "  vec2 t = (halfw - d) * v_ifw + 1.0;\n"
    "  return clamp(max(t.x, t.y), 0.0, 1.0);\n"
    "}\n"
    "void main() {\n"
    "  vec2 e = abs(fract(v_xy * 0.1) - 0.5) * 10.0;\n" /* 5 m - distance to a 10 m line */
    "  vec2 d10 = 5.0 - e;\n"
    "  float k = 1.0 - v_fade.x * cover(min(e, d10), 0.03) -\n"
    "            v_fade.y * cover(0.5 - abs(fract(v_xy) - 0.5), 0.015);\n"
    "  vec3 c = mix(u_base * k, u_light, v_fade.z * cover(d10, 0.06));\n"
    "  o_col = vec4(mix(c, vec3(FOG), v_fog), 1.0);\n"
    "}\n";

/* What both shadow vertex shaders begin with: the cube's vertex and the instance's model
 * matrix, the view-projection and the sun; then, in main, the model matrix M and its
 * columns' squared lengths s2 (to turn a face's normal with it). */
#define SHADOW_VS_HEAD                                                                             \
    "#version 330 core\n"                                                                          \
    "layout(location=0) in vec3 a_pos;\n"                                                          \
    "layout(location=1) in vec3 a_nrm;\n"                                                          \
    "layout(location=2) in vec4 i_m0;\n"                                                           \
    "layout(location=3) in vec4 i_m1;\n"                                                           \
    "layout(location=4) in vec4 i_m2;\n"                                                           \
    "layout(location=5) in vec4 i_m3;\n"                                                           \
    "uniform mat4 u_vp;\n"                                                                         \
    "uniform vec3 u_sun;\n"
#define SHADOW_VS_MODEL                                                                            \
    "  mat4 M = mat4(i_m0, i_m1, i_m2, i_m3);\n"                                                   \
    "  vec3 s2 = vec3(dot(i_m0.xyz, i_m0.xyz), dot(i_m1.xyz, i_m1.xyz), dot(i_m2.xyz, "            \
    "i_m2.xyz));\n"

/* A box squashed onto the plane z = u_z along the sun (as gfx_shadow_point does); a box that
 * does not rise above the plane casts nothing on it (the receiving roof itself). Only the
 * faces that look towards the sun are drawn (the others collapse to a point outside the
 * view): for a box their projections tile its shadow exactly once, so no pixel is
 * rasterized twice for one box. Points below the plane stay where they meet it. The shadow
 * fades with the fog so that distant shadows do not stand out of the haze. */
static const char *shadow_vs = SHADOW_VS_HEAD
    "uniform float u_z;\n"
    "uniform float u_alpha;\n"
    "out float v_a;\n"
    "out vec2 v_xy;\n" GLSL_FOG "void main() {\n" SHADOW_VS_MODEL
    "  float top = i_m3.z + abs(i_m0.z) + abs(i_m1.z) + abs(i_m2.z);\n"
    "  if (top <= u_z + 1e-3 || dot(mat3(M) * (a_nrm / max(s2, vec3(1e-12))), u_sun) <= 0.0) {\n"
    "    gl_Position = vec4(0.0, 0.0, -2.0, 1.0); v_a = 0.0; v_xy = vec2(0.0); return;\n"
    "  }\n"
    "  vec4 wp = M * vec4(a_pos, 1.0);\n"
    "  float h = max(wp.z - u_z, 0.0);\n"
    "  vec3 p = vec3(wp.xy - u_sun.xy * (h / u_sun.z), u_z);\n"
    "  v_xy = p.xy;\n"
    "  gl_Position = u_vp * vec4(p, 1.0);\n"
    "  v_a = u_alpha * (1.0 - fog_of(gl_Position.w));\n"
    "}\n";

static const char *shadow_fs = "#version 330 core\n"
                               "in float v_a;\n"
                               "out vec4 o_col;\n"
                               "void main() { o_col = vec4(0.0, 0.0, 0.0, v_a); }\n";

/* The same shadow on the plane of a receiver's top (a roof, a pad, a truck bed), kept to its
 * rectangle: u_rect its centre and half sizes, u_cs the cos and sin of its yaw. A separate
 * program, so that the ground's shadows keep a shader without a discard. */
static const char *shadow_clip_fs =
    "#version 330 core\n"
    "in float v_a;\n"
    "in vec2 v_xy;\n"
    "uniform vec4 u_rect;\n"
    "uniform vec2 u_cs;\n"
    "out vec4 o_col;\n"
    "void main() {\n"
    "  vec2 d = v_xy - u_rect.xy;\n"
    "  vec2 l = vec2(u_cs.x * d.x + u_cs.y * d.y, u_cs.x * d.y - u_cs.y * d.x);\n"
    "  if (any(greaterThan(abs(l), u_rect.zw))) discard;\n"
    "  o_col = vec4(0.0, 0.0, 0.0, v_a);\n"
    "}\n";

/* The same shadow on a face of any direction (a wall's side, a crane part's face): the plane
 * n . x = u_d (just in front of the face) instead of z = u_z, points on the wrong side of it
 * staying where they meet it; v_xy are the face's own coordinates (along u_e1, u_e2 from u_c)
 * for shadow_clip_fs to keep its rectangle. */
static const char *shadow_wall_vs = SHADOW_VS_HEAD
    "uniform vec3 u_n;\n"
    "uniform float u_d;\n"
    "uniform vec3 u_c;\n"
    "uniform vec3 u_e1;\n"
    "uniform vec3 u_e2;\n"
    "uniform float u_alpha;\n"
    "out float v_a;\n"
    "out vec2 v_xy;\n" GLSL_FOG "void main() {\n" SHADOW_VS_MODEL
    "  float front = dot(u_n, i_m3.xyz) + abs(dot(u_n, i_m0.xyz)) + abs(dot(u_n, i_m1.xyz)) +\n"
    "                abs(dot(u_n, i_m2.xyz));\n"
    "  if (front <= u_d + 1e-3 || dot(mat3(M) * (a_nrm / max(s2, vec3(1e-12))), u_sun) <= 0.0) {\n"
    "    gl_Position = vec4(0.0, 0.0, -2.0, 1.0); v_a = 0.0; v_xy = vec2(0.0); return;\n"
    "  }\n"
    "  vec3 wp = (M * vec4(a_pos, 1.0)).xyz;\n"
    "  float h = max(dot(u_n, wp) - u_d, 0.0);\n"
    "  vec3 p = wp - u_sun * (h / dot(u_n, u_sun));\n"
    "  v_xy = vec2(dot(p - u_c, u_e1), dot(p - u_c, u_e2));\n"
    "  gl_Position = u_vp * vec4(p, 1.0);\n"
    "  v_a = u_alpha * (1.0 - fog_of(gl_Position.w));\n"
    "}\n";

/* u_z: 0 for the overlay (no depth test), -1 (the near plane) for the backdrops */
static const char *hud_vs = "#version 330 core\n"
                            "layout(location=0) in vec2 a_pos;\n"
                            "layout(location=1) in vec2 a_uv;\n"
                            "layout(location=2) in vec4 a_col;\n"
                            "uniform vec2 u_screen;\n"
                            "uniform float u_z;\n"
                            "out vec2 v_uv;\n"
                            "out vec4 v_col;\n"
                            "void main() {\n"
                            "  v_uv = a_uv; v_col = a_col;\n"
                            "  gl_Position = vec4(a_pos.x / u_screen.x * 2.0 - 1.0, 1.0 - a_pos.y "
                            "/ u_screen.y * 2.0, u_z, 1.0);\n"
                            "}\n";

/* Solid rectangles carry u < 0 and take their alpha from the vertex; glyphs sample the atlas.
 * llvmpipe fetches the texture for a whole block of pixels whatever the branch decides, so
 * the opaque backdrops, the largest solid areas of the HUD, are drawn with hud_solid_fs,
 * which has no texture at all (2 % of a frame, docs/client.md). */
static const char *hud_fs = "#version 330 core\n"
                            "in vec2 v_uv;\n"
                            "in vec4 v_col;\n"
                            "uniform sampler2D u_atlas;\n"
                            "out vec4 o_col;\n"
                            "void main() {\n"
                            "  float a = v_col.a;\n"
                            "  if (v_uv.x >= 0.0) a *= texture(u_atlas, v_uv).r;\n"
                            "  o_col = vec4(v_col.rgb, a);\n"
                            "}\n";

static const char *hud_solid_fs = "#version 330 core\n"
                                  "in vec2 v_uv;\n"
                                  "in vec4 v_col;\n"
                                  "out vec4 o_col;\n"
                                  "void main() { o_col = v_col; }\n";

/* The constants the shaders share, put in front of every shader's source after #version. */
static const char *shader_defines(void)
{
    static char buf[160];
    if (!buf[0])
        snprintf(buf, sizeof buf, "#define FOG %.3f, %.3f, %.3f\n", FOG_RGB);
    return buf;
}

static GLuint compile(GLenum type, const char *src, char *err, size_t errlen)
{
    /* "#version 330 core\n" must stay first: split it off and insert the defines after it */
    const char *nl = strchr(src, '\n');
    const char *parts[3] = {src, shader_defines(), nl ? nl + 1 : ""};
    GLint lens[3] = {nl ? (GLint)(nl + 1 - src) : (GLint)strlen(src), -1, -1};
    GLuint s = glCreateShader(type);
    glShaderSource(s, 3, parts, lens);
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

/* Software rasterizers (Mesa's llvmpipe and softpipe, the classic swrast) pay about 10 ms a
 * frame at 1280 x 720 for any multisampling (docs/client.md), so they get none unless asked. */
static int is_software(const char *renderer)
{
    return renderer && (strstr(renderer, "llvmpipe") || strstr(renderer, "softpipe") ||
                        strstr(renderer, "Software") || strstr(renderer, "swrast"));
}

static void ms_release(gfx_renderer *r)
{
    if (r->ms_fbo)
        glDeleteFramebuffers(1, &r->ms_fbo);
    if (r->ms_color)
        glDeleteRenderbuffers(1, &r->ms_color);
    if (r->ms_depth)
        glDeleteRenderbuffers(1, &r->ms_depth);
    r->ms_fbo = r->ms_color = r->ms_depth = 0;
    r->ms_w = r->ms_h = 0;
}

/* (Re)creates the multisampled target for a w x h framebuffer; on failure multisampling is
 * switched off for good (and said in the info string). */
static void ms_ensure(gfx_renderer *r, int w, int h)
{
    if (r->samples <= 0 || (r->ms_fbo && r->ms_w == w && r->ms_h == h) || w <= 0 || h <= 0)
        return;
    ms_release(r);
    glGenFramebuffers(1, &r->ms_fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, r->ms_fbo);
    glGenRenderbuffers(1, &r->ms_color);
    glBindRenderbuffer(GL_RENDERBUFFER, r->ms_color);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, r->samples, GL_RGBA8, w, h);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, r->ms_color);
    glGenRenderbuffers(1, &r->ms_depth);
    glBindRenderbuffer(GL_RENDERBUFFER, r->ms_depth);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, r->samples, GL_DEPTH24_STENCIL8, w, h);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_STENCIL_ATTACHMENT, GL_RENDERBUFFER,
                              r->ms_depth);
    int ok = glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    glBindRenderbuffer(GL_RENDERBUFFER, 0);
    if (!ok) {
        ms_release(r);
        r->samples = 0;
        size_t l = strlen(r->info);
        snprintf(r->info + l, sizeof r->info - l, " (multisampled target refused: off)");
        return;
    }
    r->ms_w = w;
    r->ms_h = h;
}

gfx_renderer *gfx_renderer_create(int samples, char *err, size_t errlen)
{
    gfx_renderer *r = calloc(1, sizeof *r);
    if (!r) {
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    const char *name = (const char *)glGetString(GL_RENDERER);
    GLint max_samples = 0;
    glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
    int soft = is_software(name);
    r->samples = samples >= 0 ? samples : soft ? 0 : 4;
    if (r->samples > max_samples)
        r->samples = max_samples;
    if (r->samples == 1)
        r->samples = 0;
    snprintf(r->info, sizeof r->info, "%s, OpenGL %s, %d x MSAA%s", name ? name : "?",
             (const char *)glGetString(GL_VERSION), r->samples,
             samples < 0 && soft ? " (software renderer: --msaa N turns it on)" : "");
    if (!(r->prog_box = link(box_vs, box_fs, err, errlen)) ||
        !(r->prog_ground = link(ground_vs, ground_fs, err, errlen)) ||
        !(r->prog_shadow = link(shadow_vs, shadow_fs, err, errlen)) ||
        !(r->prog_hud = link(hud_vs, hud_fs, err, errlen)) ||
        !(r->prog_solid = link(hud_vs, hud_solid_fs, err, errlen)) ||
        !(r->prog_shadow_clip = link(shadow_vs, shadow_clip_fs, err, errlen)) ||
        !(r->prog_shadow_wall = link(shadow_wall_vs, shadow_clip_fs, err, errlen))) {
        gfx_renderer_destroy(r);
        return NULL;
    }
    r->ub_vp = glGetUniformLocation(r->prog_box, "u_vp");
    r->ub_sun = glGetUniformLocation(r->prog_box, "u_sun");
    r->ub_pix = glGetUniformLocation(r->prog_box, "u_pix");
    r->ub_eye = glGetUniformLocation(r->prog_box, "u_eye");
    r->ug_vp = glGetUniformLocation(r->prog_ground, "u_vp");
    r->ug_z = glGetUniformLocation(r->prog_ground, "u_z");
    r->ug_base = glGetUniformLocation(r->prog_ground, "u_base");
    r->ug_light = glGetUniformLocation(r->prog_ground, "u_light");
    r->ug_grid = glGetUniformLocation(r->prog_ground, "u_grid");
    r->ug_eye = glGetUniformLocation(r->prog_ground, "u_eye");
    r->ug_pix = glGetUniformLocation(r->prog_ground, "u_pix");
    r->us_vp = glGetUniformLocation(r->prog_shadow, "u_vp");
    r->us_sun = glGetUniformLocation(r->prog_shadow, "u_sun");
    r->us_z = glGetUniformLocation(r->prog_shadow, "u_z");
    r->us_alpha = glGetUniformLocation(r->prog_shadow, "u_alpha");
    r->uc_vp = glGetUniformLocation(r->prog_shadow_clip, "u_vp");
    r->uc_sun = glGetUniformLocation(r->prog_shadow_clip, "u_sun");
    r->uc_z = glGetUniformLocation(r->prog_shadow_clip, "u_z");
    r->uc_alpha = glGetUniformLocation(r->prog_shadow_clip, "u_alpha");
    r->uc_rect = glGetUniformLocation(r->prog_shadow_clip, "u_rect");
    r->uc_cs = glGetUniformLocation(r->prog_shadow_clip, "u_cs");
    r->uw_vp = glGetUniformLocation(r->prog_shadow_wall, "u_vp");
    r->uw_sun = glGetUniformLocation(r->prog_shadow_wall, "u_sun");
    r->uw_n = glGetUniformLocation(r->prog_shadow_wall, "u_n");
    r->uw_d = glGetUniformLocation(r->prog_shadow_wall, "u_d");
    r->uw_c = glGetUniformLocation(r->prog_shadow_wall, "u_c");
    r->uw_e1 = glGetUniformLocation(r->prog_shadow_wall, "u_e1");
    r->uw_e2 = glGetUniformLocation(r->prog_shadow_wall, "u_e2");
    r->uw_alpha = glGetUniformLocation(r->prog_shadow_wall, "u_alpha");
    r->uw_rect = glGetUniformLocation(r->prog_shadow_wall, "u_rect");
    r->uw_cs = glGetUniformLocation(r->prog_shadow_wall, "u_cs");
    r->uh_screen = glGetUniformLocation(r->prog_hud, "u_screen");
    r->uh_atlas = glGetUniformLocation(r->prog_hud, "u_atlas");
    r->uh_z = glGetUniformLocation(r->prog_hud, "u_z");
    r->uq_screen = glGetUniformLocation(r->prog_solid, "u_screen");
    r->uq_z = glGetUniformLocation(r->prog_solid, "u_z");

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

    /* the ground: a centre and GROUND_RINGS rings of GROUND_SEGS vertices, radii growing by
     * GROUND_GROWTH from 1 m to beyond GROUND_RADIUS; counter-clockwise seen from above */
    float ring_xy[2 * (1 + GROUND_RINGS * GROUND_SEGS)];
    unsigned short ring_idx[3 * GROUND_SEGS * (1 + 2 * (GROUND_RINGS - 1))];
    int nv = 0, ni = 0;
    ring_xy[nv++] = 0;
    ring_xy[nv++] = 0;
    double rad = 1.0;
    for (int i = 0; i < GROUND_RINGS; i++, rad *= GROUND_GROWTH) {
        double rr = i == GROUND_RINGS - 1 ? GROUND_RADIUS : rad;
        for (int j = 0; j < GROUND_SEGS; j++) {
            double a = 6.283185307179586 * j / GROUND_SEGS;
            ring_xy[nv++] = (float)(rr * cos(a));
            ring_xy[nv++] = (float)(rr * sin(a));
        }
    }
    for (int j = 0; j < GROUND_SEGS; j++) {
        int j1 = (j + 1) % GROUND_SEGS;
        ring_idx[ni++] = 0;
        ring_idx[ni++] = (unsigned short)(1 + j);
        ring_idx[ni++] = (unsigned short)(1 + j1);
    }
    for (int i = 0; i + 1 < GROUND_RINGS; i++)
        for (int j = 0; j < GROUND_SEGS; j++) {
            int j1 = (j + 1) % GROUND_SEGS;
            unsigned short a = (unsigned short)(1 + i * GROUND_SEGS + j),
                           b = (unsigned short)(1 + i * GROUND_SEGS + j1),
                           c = (unsigned short)(1 + (i + 1) * GROUND_SEGS + j),
                           d = (unsigned short)(1 + (i + 1) * GROUND_SEGS + j1);
            ring_idx[ni++] = a;
            ring_idx[ni++] = c;
            ring_idx[ni++] = b;
            ring_idx[ni++] = b;
            ring_idx[ni++] = c;
            ring_idx[ni++] = d;
        }
    r->n_ground_idx = ni;
    glGenVertexArrays(1, &r->vao_ground);
    glBindVertexArray(r->vao_ground);
    glGenBuffers(1, &r->vbo_ground);
    glBindBuffer(GL_ARRAY_BUFFER, r->vbo_ground);
    glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)(nv * sizeof(float)), ring_xy, GL_STATIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 2 * sizeof(float), (void *)0);
    glGenBuffers(1, &r->ibo_ground);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, r->ibo_ground);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, (GLsizeiptr)(ni * sizeof(unsigned short)), ring_idx,
                 GL_STATIC_DRAW);

    glGenVertexArrays(1, &r->vao_hud);
    glBindVertexArray(r->vao_hud);
    glGenBuffers(1, &r->vbo_hud);
    glBindBuffer(GL_ARRAY_BUFFER, r->vbo_hud);
    /* the backdrops' vertices after the overlay's: both uploaded before the frame's first draw */
    glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)(HUD_VBO_VERTS * sizeof(hud_vert)), NULL,
                 GL_DYNAMIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, sizeof(hud_vert), (void *)0);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, sizeof(hud_vert), (void *)(2 * sizeof(float)));
    glEnableVertexAttribArray(2);
    glVertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, sizeof(hud_vert), (void *)(4 * sizeof(float)));
    glBindVertexArray(0);

    /* The atlas gets its storage now and its glyphs later (gfx_renderer_set_font), so that a
     * warm-up draw compiles the HUD shader for the texture format it will really sample. */
    glGenTextures(1, &r->atlas);
    glBindTexture(GL_TEXTURE_2D, r->atlas);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_R8, HUD_ATLAS_W, HUD_ATLAS_H, 0, GL_RED, GL_UNSIGNED_BYTE,
                 NULL);
    /* glyphs are drawn at their baked size on whole pixels: nearest is exact, and cheaper */
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, 0);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glBindTexture(GL_TEXTURE_2D, 0);
    return r;
}

void gfx_renderer_set_font(gfx_renderer *r, const hud_font *font)
{
    if (!font || !font->atlas)
        return;
    glBindTexture(GL_TEXTURE_2D, r->atlas);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, HUD_ATLAS_W, HUD_ATLAS_H, GL_RED, GL_UNSIGNED_BYTE,
                    font->atlas);
    glBindTexture(GL_TEXTURE_2D, 0);
}

void gfx_renderer_destroy(gfx_renderer *r)
{
    if (!r)
        return;
    GLuint progs[7] = {r->prog_box,   r->prog_ground,      r->prog_shadow,     r->prog_hud,
                       r->prog_solid, r->prog_shadow_clip, r->prog_shadow_wall};
    for (int i = 0; i < 7; i++)
        if (progs[i])
            glDeleteProgram(progs[i]);
    GLuint bufs[5] = {r->vbo_cube, r->vbo_inst, r->vbo_ground, r->ibo_ground, r->vbo_hud};
    for (int i = 0; i < 5; i++)
        if (bufs[i])
            glDeleteBuffers(1, &bufs[i]);
    GLuint vaos[3] = {r->vao, r->vao_ground, r->vao_hud};
    for (int i = 0; i < 3; i++)
        if (vaos[i])
            glDeleteVertexArrays(1, &vaos[i]);
    if (r->atlas)
        glDeleteTextures(1, &r->atlas);
    ms_release(r);
    free(r);
}

const char *gfx_renderer_info(const gfx_renderer *r)
{
    return r->info;
}

int gfx_renderer_samples(const gfx_renderer *r)
{
    return r->samples;
}

/* Draws count HUD vertices from `first` in the HUD buffer at NDC depth z (window pixels of
 * win_w x win_h), with the atlas (text) or without it (solid: solid rectangles only); the
 * caller sets the depth test and blending. */
static void draw_hud(gfx_renderer *r, int first, int count, float z, int win_w, int win_h,
                     int solid)
{
    if (solid) {
        glUseProgram(r->prog_solid);
        glUniform2f(r->uq_screen, (float)win_w, (float)win_h);
        glUniform1f(r->uq_z, z);
    } else {
        glUseProgram(r->prog_hud);
        glUniform2f(r->uh_screen, (float)win_w, (float)win_h);
        glUniform1f(r->uh_z, z);
        glActiveTexture(GL_TEXTURE0);
        glBindTexture(GL_TEXTURE_2D, r->atlas);
        glUniform1i(r->uh_atlas, 0);
    }
    glBindVertexArray(r->vao_hud);
    glDrawArrays(GL_TRIANGLES, first, count);
}

/* The scissor (x, y, w, h in GL's window pixels) round the picture of the n points pts,
 * within the bounds lo_x, lo_y .. hi_x, hi_y (the viewport, or an inset's scissor); the
 * whole bounds when a point is behind the eye. 0 when it is off the picture. */
static int points_scissor(const gfx_mat4 *vp, const GLint vpt[4], const int bound[4],
                          const vec3 *pts, int n, int out[4])
{
    const float *m = vp->m;
    double x0 = 1e30, y0 = 1e30, x1 = -1e30, y1 = -1e30;
    int behind = 0;
    for (int k = 0; k < n && !behind; k++) {
        vec3 w = pts[k];
        double cx = m[0] * w.x + m[4] * w.y + m[8] * w.z + m[12];
        double cy = m[1] * w.x + m[5] * w.y + m[9] * w.z + m[13];
        double cw = m[3] * w.x + m[7] * w.y + m[11] * w.z + m[15];
        if (cw <= 1e-6) {
            behind = 1; /* a corner behind the eye: no bound from the corners */
            break;
        }
        double px = vpt[0] + (cx / cw + 1) * 0.5 * vpt[2];
        double py = vpt[1] + (cy / cw + 1) * 0.5 * vpt[3];
        x0 = px < x0 ? px : x0;
        x1 = px > x1 ? px : x1;
        y0 = py < y0 ? py : y0;
        y1 = py > y1 ? py : y1;
    }
    int sx0 = bound[0], sy0 = bound[1], sx1 = bound[2], sy1 = bound[3];
    if (!behind) {
        sx0 = (int)floor(x0) - 1 > sx0 ? (int)floor(x0) - 1 : sx0;
        sy0 = (int)floor(y0) - 1 > sy0 ? (int)floor(y0) - 1 : sy0;
        sx1 = (int)ceil(x1) + 1 < sx1 ? (int)ceil(x1) + 1 : sx1;
        sy1 = (int)ceil(y1) + 1 < sy1 ? (int)ceil(y1) + 1 : sy1;
    }
    if (sx1 <= sx0 || sy1 <= sy0)
        return 0;
    out[0] = sx0, out[1] = sy0, out[2] = sx1 - sx0, out[3] = sy1 - sy0;
    return 1;
}

/* The bounds a receiver's scissor stays within: the viewport, and an inset's scissor. */
static void scissor_bounds(GLint vpt[4], int bound[4], GLboolean *had, GLint sb[4])
{
    glGetIntegerv(GL_VIEWPORT, vpt);
    *had = glIsEnabled(GL_SCISSOR_TEST);
    glGetIntegerv(GL_SCISSOR_BOX, sb);
    bound[0] = vpt[0], bound[1] = vpt[1], bound[2] = vpt[0] + vpt[2], bound[3] = vpt[1] + vpt[3];
    if (*had) { /* the inset's scissor stays the outer bound */
        bound[0] = sb[0] > bound[0] ? sb[0] : bound[0];
        bound[1] = sb[1] > bound[1] ? sb[1] : bound[1];
        bound[2] = sb[0] + sb[2] < bound[2] ? sb[0] + sb[2] : bound[2];
        bound[3] = sb[1] + sb[3] < bound[3] ? sb[1] + sb[3] : bound[3];
    }
}

static void scissor_restore(GLboolean had, const GLint sb[4])
{
    if (had)
        glScissor(sb[0], sb[1], sb[2], sb[3]);
    else
        glDisable(GL_SCISSOR_TEST);
}

/* Step 3 on the receivers (roofs, pads, truck beds), with the ground's shadow state (blend,
 * stencil, no depth writes): every box squashed onto the plane just above each top that the
 * camera sees from above, in a scissor round the top's picture (llvmpipe then rasterizes
 * little more than the top), the fragment shader keeping the rectangle. The depth test
 * against the top itself (pulled forward by a polygon offset) hides what stands in front.
 * The stencil the ground's shadows left lets a pixel darken once here as well. */
static void draw_recv_shadows(gfx_renderer *r, int n, const gfx_recv *recv, int n_recv,
                              const gfx_camera *cam, const gfx_mat4 *vp, vec3 sun)
{
    if (n_recv <= 0)
        return;
    GLint vpt[4], sb[4];
    int bound[4];
    GLboolean had_scissor;
    scissor_bounds(vpt, bound, &had_scissor, sb);
    glUseProgram(r->prog_shadow_clip);
    glUniformMatrix4fv(r->uc_vp, 1, GL_FALSE, vp->m);
    glUniform3f(r->uc_sun, (float)sun.x, (float)sun.y, (float)sun.z);
    glUniform1f(r->uc_alpha, SHADOW_ALPHA);
    glEnable(GL_SCISSOR_TEST);
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(-1.0f, -4.0f);
    for (int i = 0; i < n_recv; i++) {
        const gfx_recv *rv = &recv[i];
        if (cam->eye.z <= rv->z + 0.02)
            continue; /* seen from below or edge-on: its top is not in the picture */
        vec3 pts[4];
        for (int k = 0; k < 4; k++) {
            double u = k & 1 ? rv->hx : -rv->hx, v = k & 2 ? rv->hy : -rv->hy;
            pts[k] = v3(rv->cx + rv->c * u - rv->s * v, rv->cy + rv->s * u + rv->c * v, rv->z);
        }
        int sc[4];
        if (!points_scissor(vp, vpt, bound, pts, 4, sc))
            continue; /* off the picture */
        glScissor(sc[0], sc[1], sc[2], sc[3]);
        glUniform1f(r->uc_z, (float)(rv->z + 0.01));
        glUniform4f(r->uc_rect, (float)rv->cx, (float)rv->cy, (float)rv->hx, (float)rv->hy);
        glUniform2f(r->uc_cs, (float)rv->c, (float)rv->s);
        glDrawArraysInstanced(GL_TRIANGLES, 0, 36, n);
    }
    glDisable(GL_POLYGON_OFFSET_FILL);
    scissor_restore(had_scissor, sb);
}

/* 1 when a shadow of instance m (a box, the unit cube scaled and placed) falls on wall w
 * along the sun: the bounding rectangle of its corners squashed onto the wall's plane meets
 * the wall's rectangle (some corner in front of the plane). */
static int casts_on(const float *m, const gfx_wall *w, vec3 sun)
{
    double ns = w->n.x * sun.x + w->n.y * sun.y + w->n.z * sun.z;
    double u0 = 1e30, v0 = 1e30, u1 = -1e30, v1 = -1e30;
    int front = 0;
    for (int k = 0; k < 8; k++) {
        double a = k & 1 ? 1 : -1, b = k & 2 ? 1 : -1, c = k & 4 ? 1 : -1;
        vec3 p = v3(m[12] + a * m[0] + b * m[4] + c * m[8], m[13] + a * m[1] + b * m[5] + c * m[9],
                    m[14] + a * m[2] + b * m[6] + c * m[10]);
        vec3 d = v3(p.x - w->c.x, p.y - w->c.y, p.z - w->c.z);
        double h = d.x * w->n.x + d.y * w->n.y + d.z * w->n.z;
        front |= h > 0.01;
        double t = h > 0 ? h / ns : 0;
        d = v3(d.x - sun.x * t, d.y - sun.y * t, d.z - sun.z * t);
        double u = d.x * w->e1.x + d.y * w->e1.y + d.z * w->e1.z;
        double v = d.x * w->e2.x + d.y * w->e2.y + d.z * w->e2.z;
        u0 = u < u0 ? u : u0, u1 = u > u1 ? u : u1;
        v0 = v < v0 ? v : v0, v1 = v > v1 ? v : v1;
    }
    return front && u1 > -w->h1 && u0 < w->h1 && v1 > -w->h2 && v0 < w->h2;
}

/* Step 3 on the walls (the sun-facing sides of boxes, the cranes' faces), with the same
 * state as the receivers: only the instances that cast on them (the hook blocks and loads),
 * only on the walls the camera sees the front of and a shadow falls on (tested here, so most
 * frames draw none), each in a scissor round the wall's picture. */
static void draw_wall_shadows(gfx_renderer *r, const gfx_inst *inst, int n, const gfx_wall *walls,
                              int n_walls, int cast_first, int cast_n, const gfx_camera *cam,
                              const gfx_mat4 *vp, vec3 sun)
{
    if (n_walls <= 0 || cast_n <= 0 || cast_first < 0 || cast_first + cast_n > n)
        return;
    GLint vpt[4], sb[4];
    int bound[4], drawn = 0;
    GLboolean had_scissor;
    scissor_bounds(vpt, bound, &had_scissor, sb);
    for (int i = 0; i < n_walls; i++) {
        const gfx_wall *w = &walls[i];
        vec3 to_eye = v3(cam->eye.x - w->c.x, cam->eye.y - w->c.y, cam->eye.z - w->c.z);
        if (to_eye.x * w->n.x + to_eye.y * w->n.y + to_eye.z * w->n.z <= 0.02)
            continue; /* its back, or edge-on */
        int hit = 0;
        for (int k = 0; k < cast_n && !hit; k++)
            hit = casts_on(inst[cast_first + k].model, w, sun);
        if (!hit)
            continue;
        vec3 pts[4];
        for (int k = 0; k < 4; k++) {
            double u = k & 1 ? w->h1 : -w->h1, v = k & 2 ? w->h2 : -w->h2;
            pts[k] = v3(w->c.x + u * w->e1.x + v * w->e2.x, w->c.y + u * w->e1.y + v * w->e2.y,
                        w->c.z + u * w->e1.z + v * w->e2.z);
        }
        int sc[4];
        if (!points_scissor(vp, vpt, bound, pts, 4, sc))
            continue;
        if (!drawn) { /* the casters' instances from their first one, the program once */
            glUseProgram(r->prog_shadow_wall);
            glUniformMatrix4fv(r->uw_vp, 1, GL_FALSE, vp->m);
            glUniform3f(r->uw_sun, (float)sun.x, (float)sun.y, (float)sun.z);
            glUniform1f(r->uw_alpha, SHADOW_ALPHA);
            glUniform4f(r->uw_rect, 0, 0, 0, 0);
            glUniform2f(r->uw_cs, 1, 0);
            glEnable(GL_SCISSOR_TEST);
            glEnable(GL_POLYGON_OFFSET_FILL);
            glPolygonOffset(-1.0f, -4.0f);
            glBindBuffer(GL_ARRAY_BUFFER, r->vbo_inst);
            for (int a = 0; a < 4; a++)
                glVertexAttribPointer((GLuint)(2 + a), 4, GL_FLOAT, GL_FALSE, sizeof(gfx_inst),
                                      (void *)((size_t)cast_first * sizeof(gfx_inst) +
                                               (size_t)a * 4 * sizeof(float)));
            drawn = 1;
        }
        glScissor(sc[0], sc[1], sc[2], sc[3]);
        glUniform3f(r->uw_n, (float)w->n.x, (float)w->n.y, (float)w->n.z);
        glUniform1f(r->uw_d, (float)(w->c.x * w->n.x + w->c.y * w->n.y + w->c.z * w->n.z + 0.01));
        glUniform3f(r->uw_c, (float)w->c.x, (float)w->c.y, (float)w->c.z);
        glUniform3f(r->uw_e1, (float)w->e1.x, (float)w->e1.y, (float)w->e1.z);
        glUniform3f(r->uw_e2, (float)w->e2.x, (float)w->e2.y, (float)w->e2.z);
        glUniform4f(r->uw_rect, 0, 0, (float)w->h1, (float)w->h2);
        glDrawArraysInstanced(GL_TRIANGLES, 0, 36, cast_n);
    }
    if (!drawn)
        return;
    for (int a = 0; a < 4; a++) /* back to instance 0 for the other draws */
        glVertexAttribPointer((GLuint)(2 + a), 4, GL_FLOAT, GL_FALSE, sizeof(gfx_inst),
                              (void *)((size_t)a * 4 * sizeof(float)));
    glDisable(GL_POLYGON_OFFSET_FILL);
    scissor_restore(had_scissor, sb);
}

/* One frame of n instances (ground: 0 no plane and no shadows, 1 the ground with its grid,
 * 2 the sea surface), nb backdrop vertices and nv HUD overlay vertices; gfx_renderer_draw and
 * the warm-up share it so that both use the same state. */
/* Steps 1-3 of a frame (boxes, ground, shadows) into the current viewport, whose height in
 * pixels is view_h (the ground's footprint of a pixel depends on it). */
/* The walls of a frame and the instances that cast on them (gfx_scene's). */
typedef struct {
    const gfx_wall *w;
    int n, cast_first, cast_n;
} wall_set;

static void draw_scene(gfx_renderer *r, const gfx_inst *inst, int n, int ground, double ground_z,
                       double shadow_z, const gfx_recv *recv, int n_recv, const wall_set *ws,
                       const gfx_camera *cam, const gfx_mat4 *vpm, int view_h, vec3 sun)
{
    gfx_mat4 vp = *vpm;
    int fb_h = view_h;
    /* 1. boxes, first: the ground's pixels behind them then fail the early depth test,
     * which is cheaper than shading them (the ground's shader is the dearest of the frame) */
    glBindVertexArray(r->vao);
    if (n > 0) {
        glBindBuffer(GL_ARRAY_BUFFER, r->vbo_inst);
        glBufferSubData(GL_ARRAY_BUFFER, 0, (GLsizeiptr)((size_t)n * sizeof(gfx_inst)), inst);
        glEnable(GL_CULL_FACE);
        glCullFace(GL_BACK);
        glUseProgram(r->prog_box);
        glUniformMatrix4fv(r->ub_vp, 1, GL_FALSE, vp.m);
        glUniform3f(r->ub_sun, (float)sun.x, (float)sun.y, (float)sun.z);
        glUniform1f(r->ub_pix, (float)(2.0 * tan(0.5 * cam->fovy_rad) / (fb_h > 0 ? fb_h : 1)));
        glUniform3f(r->ub_eye, (float)cam->eye.x, (float)cam->eye.y, (float)cam->eye.z);
        glDrawArraysInstanced(GL_TRIANGLES, 0, 36, n);
    }

    /* 2. the ground, depth-tested but not writing depth: the depth buffer keeps only the
     * boxes, which is what the shadows test against. Up-facing, so its light is one number
     * (the box shader's formula with n = z), folded into its two colours here. */
    if (ground) {
        glEnable(GL_CULL_FACE);
        glCullFace(GL_BACK);
        glDepthMask(GL_FALSE);
        glUseProgram(r->prog_ground);
        glUniformMatrix4fv(r->ug_vp, 1, GL_FALSE, vp.m);
        float light = (float)(0.38 + 0.17 + 0.55 * sun.z);
        glUniform1f(r->ug_z, (float)ground_z);
        if (ground == 2) { /* plain water */
            glUniform3f(r->ug_base, 0.14f * light, 0.30f * light, 0.42f * light);
            glUniform1f(r->ug_grid, 0.0f);
        } else {
            glUniform3f(r->ug_base, 0.42f * light, 0.45f * light, 0.38f * light);
            glUniform1f(r->ug_grid, 1.0f);
        }
        glUniform3f(r->ug_light, 0.92f * light, 0.92f * light, 0.88f * light);
        glUniform3f(r->ug_eye, (float)cam->eye.x, (float)cam->eye.y, (float)cam->eye.z);
        glUniform1f(r->ug_pix, (float)(2.0 * tan(0.5 * cam->fovy_rad) / (fb_h > 0 ? fb_h : 1)));
        glBindVertexArray(r->vao_ground);
        glDrawElements(GL_TRIANGLES, r->n_ground_idx, GL_UNSIGNED_SHORT, (void *)0);
        glDepthMask(GL_TRUE);
        glBindVertexArray(r->vao);
    }

    /* 3. shadows on the plane. The depth buffer holds only the boxes, so a shadow fragment
     * passes wherever no box stands in front of that spot of the ground; no depth writes.
     * The stencil starts at 0 and the first shadow fragment of a pixel raises it, so where
     * shadows of different boxes overlap the ground darkens once. */
    if (ground && n > 0) {
        glDisable(GL_CULL_FACE);
        glEnable(GL_BLEND);
        glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
        glDepthMask(GL_FALSE);
        glEnable(GL_STENCIL_TEST);
        glStencilFunc(GL_EQUAL, 0, 0xFF);
        glStencilOp(GL_KEEP, GL_KEEP, GL_INCR);
        glUseProgram(r->prog_shadow);
        glUniformMatrix4fv(r->us_vp, 1, GL_FALSE, vp.m);
        glUniform3f(r->us_sun, (float)sun.x, (float)sun.y, (float)sun.z);
        glUniform1f(r->us_z, (float)shadow_z);
        glUniform1f(r->us_alpha, SHADOW_ALPHA);
        glDrawArraysInstanced(GL_TRIANGLES, 0, 36, n);
        draw_recv_shadows(r, n, recv, n_recv, cam, &vp, sun);
        if (ws)
            draw_wall_shadows(r, inst, n, ws->w, ws->n, ws->cast_first, ws->cast_n, cam, &vp, sun);
        glDisable(GL_STENCIL_TEST);
        glDepthMask(GL_TRUE);
        glDisable(GL_BLEND);
    }
    glDisable(GL_CULL_FACE);
}

/* Clears the bound target (within any scissor) to the sky, with depth and stencil, and
 * sets the depth test the scene is drawn with. */
static void clear_to_sky(void)
{
    glClearColor(0.62f, 0.75f, 0.90f, 1.0f);
    glClearStencil(0);
    glDepthMask(GL_TRUE);
    glStencilMask(0xFF);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT | GL_STENCIL_BUFFER_BIT);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
}

static void draw_frame(gfx_renderer *r, const gfx_inst *inst, int n, int ground, double ground_z,
                       double shadow_z, const gfx_recv *recv, int n_recv, const wall_set *ws,
                       const gfx_camera *cam, int fb_w, int fb_h, const hud_vert *hb, int nb,
                       const hud_vert *hv, int nv, int win_w, int win_h)
{
    vec3 sun = gfx_sun_dir();
    gfx_mat4 vp = gfx_camera_viewproj(cam, fb_h > 0 ? (double)fb_w / fb_h : 1.0);

    ms_ensure(r, fb_w, fb_h);
    glBindFramebuffer(GL_FRAMEBUFFER, r->samples > 0 ? r->ms_fbo : 0);
    glViewport(0, 0, fb_w, fb_h);
    clear_to_sky();

    /* 0. the HUD's opaque backdrops, at the near plane: nothing of the scene passes the
     * depth test behind them. Both HUD lists go into their buffer now, before any draw uses
     * it (a later upload would make llvmpipe finish the frame's drawing first). */
    if (hv && nv > 0) {
        glBindBuffer(GL_ARRAY_BUFFER, r->vbo_hud);
        glBufferSubData(GL_ARRAY_BUFFER, 0, (GLsizeiptr)((size_t)nv * sizeof(hud_vert)), hv);
    }
    if (hb && nb > 0) {
        glBindBuffer(GL_ARRAY_BUFFER, r->vbo_hud);
        glBufferSubData(GL_ARRAY_BUFFER, (GLintptr)(HUD_MAX_VERTS * sizeof(hud_vert)),
                        (GLsizeiptr)((size_t)nb * sizeof(hud_vert)), hb);
        glDepthFunc(GL_LEQUAL); /* a later backdrop over an earlier one */
        draw_hud(r, HUD_MAX_VERTS, nb, -1.0f, win_w, win_h, 1);
        glDepthFunc(GL_LESS);
    }

    draw_scene(r, inst, n, ground, ground_z, shadow_z, recv, n_recv, ws, cam, &vp, fb_h, sun);

    if (r->samples > 0) { /* resolve into the window */
        glBindFramebuffer(GL_READ_FRAMEBUFFER, r->ms_fbo);
        glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
        glBlitFramebuffer(0, 0, fb_w, fb_h, 0, 0, fb_w, fb_h, GL_COLOR_BUFFER_BIT, GL_NEAREST);
        glBindFramebuffer(GL_FRAMEBUFFER, 0);
    }

    /* 4. HUD */
    if (hv && nv > 0) {
        glDisable(GL_DEPTH_TEST);
        glEnable(GL_BLEND);
        glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
        draw_hud(r, 0, nv, 0.0f, win_w, win_h, 0);
        glDisable(GL_BLEND);
        glEnable(GL_DEPTH_TEST);
    }
    glBindVertexArray(0);
}

void gfx_renderer_draw(gfx_renderer *r, const gfx_scene *sc, const gfx_camera *cam, int fb_w,
                       int fb_h, const hud_batch *b, int win_w, int win_h)
{
    const wall_set ws = {sc->walls, sc->n_walls, sc->cast_first, sc->cast_n};
    draw_frame(r, sc->inst, sc->n, sc->ground ? (sc->sea ? 2 : 1) : 0, sc->ground_z, sc->shadow_z,
               sc->recv, sc->n_recv, &ws, cam, fb_w, fb_h, b ? b->back : NULL, b ? b->n_back : 0,
               b ? b->v : NULL, b ? b->n : 0, win_w, win_h);
}

void gfx_renderer_draw_inset(gfx_renderer *r, const gfx_scene *sc, const gfx_camera *cam, int x,
                             int y, int w, int h, int fb_w, int fb_h)
{
    if (w <= 0 || h <= 0)
        return;
    (void)fb_w;
    /* Into the window directly (not the multisampled buffer: a small picture does without),
     * inside a scissor so the clear and the draws stay in the inset; GL's rows count up. */
    int gy = fb_h - y - h;
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    glViewport(x, gy, w, h);
    glEnable(GL_SCISSOR_TEST);
    glScissor(x, gy, w, h);
    clear_to_sky();
    gfx_mat4 vp = gfx_camera_viewproj(cam, (double)w / h);
    glBindVertexArray(r->vao);
    const wall_set ws = {sc->walls, sc->n_walls, sc->cast_first, sc->cast_n};
    draw_scene(r, sc->inst, sc->n, sc->ground ? (sc->sea ? 2 : 1) : 0, sc->ground_z, sc->shadow_z,
               sc->recv, sc->n_recv, &ws, cam, &vp, h, gfx_sun_dir());
    glBindVertexArray(0);
    glDisable(GL_SCISSOR_TEST);
    glViewport(0, 0, fb_w, fb_h);
}

void gfx_renderer_warm_up(gfx_renderer *r, int fb_w, int fb_h)
{
    /* A box behind the camera and a HUD quad: every program is drawn once with the state of
     * a real frame (llvmpipe compiles its shader variants at the first draw that needs
     * them), nothing of it is visible, and the result is cleared by the next frame. */
    gfx_camera cam = {.eye = v3(0, 0, 10),
                      .fwd = v3(1, 0, 0),
                      .up = v3(0, 0, 1),
                      .fovy_rad = 1.0,
                      .znear = 0.2,
                      .zfar = 3000};
    gfx_inst in;
    gfx_mat4 m = gfx_mat4_box(NULL, v3(-50, 0, 10), v3(1, 1, 1));
    memcpy(in.model, m.m, sizeof in.model);
    in.color[0] = in.color[1] = in.color[2] = in.color[3] = 1.0f;
    hud_vert hv[6];
    memset(hv, 0, sizeof hv);
    /* a receiver in front of the camera, so its program is compiled too */
    const gfx_recv rv = {.cx = 30, .cy = 0, .hx = 2, .hy = 2, .c = 1, .s = 0, .z = 1};
    /* and a wall the box's shadow falls on: the wall program too */
    vec3 sun = gfx_sun_dir();
    const gfx_wall wall = {.c = v3(-50 - 3 * sun.x, -3 * sun.y, 10),
                           .n = gfx_v3norm(v3(sun.x, sun.y, 0)),
                           .e1 = gfx_v3norm(v3(-sun.y, sun.x, 0)),
                           .e2 = v3(0, 0, 1),
                           .h1 = 5,
                           .h2 = 5};
    const wall_set ws = {&wall, 1, 0, 1};
    draw_frame(r, &in, 1, 1, 0.0, 0.0, &rv, 1, &ws, &cam, fb_w, fb_h, hv, 6, hv, 6, fb_w, fb_h);
    glFinish();
}

void gfx_renderer_read(gfx_renderer *r, int w, int h, uint8_t *rgb)
{
    (void)r;
    glFinish();
    glReadBuffer(GL_BACK);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, w, h, GL_RGB, GL_UNSIGNED_BYTE, rgb);
}
