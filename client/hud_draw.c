/*
 * hud_draw.c: the 2D layer. A batch of textured, coloured triangles in window pixels (y
 * down) that gfx_gl.c draws in one call over the scene: solid rectangles carry u < 0 (no
 * texture), text the baked glyphs. On top of it, the HUD panels: the load moment
 * indicator (radius, boom angle or trolley position, hook height, load, rated capacity,
 * capacity bar green/yellow/red with CUT-OUT, wind), the hand-signal banner, event
 * messages, connection quality and roster, the help overlay. Fixed arrays, no allocation.
 */
#include "gfx_local.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

void hud_batch_clear(hud_batch *b)
{
    b->n = 0;
    b->n_back = 0;
}

static void vert(hud_vert *p, float x, float y, float u, float v, const float c[4])
{
    p->x = x;
    p->y = y;
    p->u = u;
    p->v = v;
    p->r = c[0];
    p->g = c[1];
    p->b = c[2];
    p->a = c[3];
}

/* Two triangles appended to list (*n vertices of cap); nothing when they do not fit. */
static void quad(hud_vert *list, int *n, int cap, float x0, float y0, float x1, float y1, float u0,
                 float v0, float u1, float v1, const float c[4])
{
    if (*n + 6 > cap)
        return;
    hud_vert *p = list + *n;
    vert(p++, x0, y0, u0, v0, c);
    vert(p++, x1, y0, u1, v0, c);
    vert(p++, x1, y1, u1, v1, c);
    vert(p++, x0, y0, u0, v0, c);
    vert(p++, x1, y1, u1, v1, c);
    vert(p, x0, y1, u0, v1, c);
    *n += 6;
}

void hud_rect(hud_batch *b, float x, float y, float w, float h, const float c[4])
{
    /* u < 0: solid, the renderer skips the atlas (the atlas's white corner would give the
     * same colour at the price of a texture fetch per pixel) */
    quad(b->v, &b->n, HUD_MAX_VERTS, x, y, x + w, y + h, -1, -1, -1, -1, c);
}

void hud_backdrop(hud_batch *b, float x, float y, float w, float h, const float rgb[3])
{
    const float c[4] = {rgb[0], rgb[1], rgb[2], 1.0f};
    quad(b->back, &b->n_back, 6 * HUD_MAX_BACKDROPS, x, y, x + w, y + h, -1, -1, -1, -1, c);
}

float hud_text_width(const hud_font *f, int size, const char *s)
{
    if (!f || !f->ok)
        return 0;
    float w = 0;
    for (; *s; s++) {
        int ch = (unsigned char)*s;
        if (ch < 32 || ch >= 128)
            ch = '?';
        w += f->g[size][ch - 32].xadvance;
    }
    return w;
}

float hud_text(hud_batch *b, int size, float x, float y, const float c[4], const char *s)
{
    const hud_font *f = b->font;
    if (!f || !f->ok)
        return 0;
    float x0 = x;
    for (; *s; s++) {
        int ch = (unsigned char)*s;
        if (ch < 32 || ch >= 128)
            ch = '?';
        const hud_glyph *g = &f->g[size][ch - 32];
        float gx = floorf(x + g->xoff + 0.5f), gy = floorf(y + g->yoff + 0.5f);
        quad(b->v, &b->n, HUD_MAX_VERTS, gx, gy, gx + (g->x1 - g->x0), gy + (g->y1 - g->y0),
             g->x0 / HUD_ATLAS_W, g->y0 / HUD_ATLAS_H, g->x1 / HUD_ATLAS_W, g->y1 / HUD_ATLAS_H, c);
        x += g->xadvance;
    }
    return x - x0;
}

#define LMI_X 12.0f
#define LMI_Y 12.0f
#define LMI_W 330.0f
#define LMI_H 262.0f

void hud_capacity_bar_rect(int w, int h, float *x, float *y, float *bw, float *bh)
{
    (void)w;
    (void)h;
    *x = LMI_X + 14;
    *y = LMI_Y + 178;
    *bw = LMI_W - 28;
    *bh = 28;
}

void hud_signal_banner_rect(int w, int h, float *x, float *y, float *bw, float *bh)
{
    (void)h;
    float left = LMI_X + LMI_W + 16;
    float width = (float)w - left - 12 < 640 ? (float)w - left - 12 : 640;
    float cx = (float)w * 0.5f - width * 0.5f;
    if (cx < left)
        cx = left;
    *x = cx;
    *y = 12;
    *bw = width;
    *bh = 100;
}

void hud_capacity_color(double pct, float c[4])
{
    c[3] = 1;
    if (pct >= 100) {
        c[0] = 0.90f, c[1] = 0.08f, c[2] = 0.06f;
    } else if (pct >= 90) {
        c[0] = 0.98f, c[1] = 0.85f, c[2] = 0.05f;
    } else {
        c[0] = 0.10f, c[1] = 0.80f, c[2] = 0.15f;
    }
}

void hud_signal_color(int sig, float c[4])
{
    c[3] = 0.92f;
    if (sig == SIG_STOP || sig == SIG_EMERGENCY_STOP || sig == SIG_DOG_EVERYTHING) {
        c[0] = 0.85f, c[1] = 0.05f, c[2] = 0.05f;
    } else {
        c[0] = 0.05f, c[1] = 0.35f, c[2] = 0.90f;
    }
}

static const float WHITE[4] = {1, 1, 1, 1};
static const float GREY[4] = {0.75f, 0.78f, 0.8f, 1};
/* Panel backgrounds are opaque, as an LMI's screen is (hud_backdrop) */
static const float PANEL[3] = {0.07f, 0.08f, 0.10f};

static void lmi_line(hud_batch *b, float y, const char *label, const char *value)
{
    hud_text(b, 0, LMI_X + 14, y, GREY, label);
    hud_text(b, 1, LMI_X + LMI_W - 14 - hud_text_width(b->font, 1, value), y + 2, WHITE, value);
}

static void fmt_len(char *out, size_t n, double m, int imperial)
{
    if (imperial)
        snprintf(out, n, "%.1f ft", m * 3.28084);
    else
        snprintf(out, n, "%.2f m", m);
}

static void fmt_mass(char *out, size_t n, double kg, int imperial)
{
    if (imperial)
        snprintf(out, n, "%.0f lb", kg * 2.20462);
    else
        snprintf(out, n, "%.2f t", kg / 1000.0);
}

static void draw_lmi(hud_batch *b, const hud_info *hi)
{
    char v[64];
    hud_backdrop(b, LMI_X, LMI_Y, LMI_W, LMI_H, PANEL);
    const crane_def *c = hi->scn && hi->crane >= 0 && hi->crane < hi->scn->n_cranes
                             ? &hi->scn->cranes[hi->crane]
                             : NULL;
    snprintf(v, sizeof v, "LMI  %s", c ? c->id : "-");
    hud_text(b, 1, LMI_X + 14, LMI_Y + 26, WHITE, v);
    float y = LMI_Y + 54;
    fmt_len(v, sizeof v, hi->radius_m, hi->imperial);
    lmi_line(b, y, "RADIUS", v);
    y += 24;
    if (hi->has_trolley) {
        fmt_len(v, sizeof v, hi->trolley_m, hi->imperial);
        lmi_line(b, y, "TROLLEY", v);
    } else if (hi->has_boom) {
        snprintf(v, sizeof v, "%.1f deg", hi->boom_deg);
        lmi_line(b, y, "BOOM ANGLE", v);
    } else {
        lmi_line(b, y, "BOOM", "-");
    }
    y += 24;
    fmt_len(v, sizeof v, hi->hook_z, hi->imperial);
    lmi_line(b, y, "HOOK HEIGHT", v);
    y += 24;
    fmt_mass(v, sizeof v, hi->load_kg, hi->imperial);
    lmi_line(b, y, "LOAD", v);
    y += 24;
    fmt_mass(v, sizeof v, hi->capacity_kg, hi->imperial);
    lmi_line(b, y, "RATED CAPACITY", v);

    float bx, by, bw, bh;
    hud_capacity_bar_rect(hi->w, hi->h, &bx, &by, &bw, &bh);
    const float back[4] = {0.2f, 0.2f, 0.22f, 1};
    hud_rect(b, bx, by, bw, bh, back);
    float col[4];
    hud_capacity_color(hi->capacity_pct, col);
    double frac = hi->capacity_pct / 120.0;
    if (frac < 0.03)
        frac = 0.03; /* a sliver of colour even when empty: the colour is the message */
    if (frac > 1)
        frac = 1;
    hud_rect(b, bx, by, (float)(bw * frac), bh, col);
    const float tick[4] = {1, 1, 1, 0.9f};
    hud_rect(b, bx + bw * (90.0f / 120.0f), by - 4, 2, bh + 8, tick);
    hud_rect(b, bx + bw * (100.0f / 120.0f), by - 4, 2, bh + 8, tick);
    snprintf(v, sizeof v, "%.1f %%", hi->capacity_pct);
    const float dark[4] = {0, 0, 0, 1};
    hud_text(b, 1, bx + 8, by + 21, dark, v);
    if (hi->cutout) {
        const float red[4] = {1, 0.15f, 0.1f, 1};
        hud_text(b, 1, bx + bw - hud_text_width(b->font, 1, "CUT-OUT") - 6, by + bh + 26, red,
                 "CUT-OUT");
    } else if (hi->warning || hi->capacity_pct >= 90) {
        const float yel[4] = {1, 0.85f, 0.05f, 1};
        hud_text(b, 1, bx + bw - hud_text_width(b->font, 1, "WARNING") - 6, by + bh + 26, yel,
                 "WARNING");
    }
    if (hi->halt) {
        const float red[4] = {1, 0.2f, 0.1f, 1};
        hud_text(b, 0, bx, by + bh + 24, red, "HALT (G)");
    }
    if (hi->imperial)
        snprintf(v, sizeof v, "WIND %.1f mph  from %.0f deg", hi->wind_mps * 2.23694,
                 fmod(hi->wind_dir_rad * 57.29578 + 180.0 + 720.0, 360.0));
    else
        snprintf(v, sizeof v, "WIND %.1f m/s  from %.0f deg", hi->wind_mps,
                 fmod(hi->wind_dir_rad * 57.29578 + 180.0 + 720.0, 360.0));
    hud_text(b, 0, LMI_X + 14, LMI_Y + LMI_H - 12, GREY, v);
}

static void draw_signal(hud_batch *b, const hud_info *hi)
{
    if (!hi->signal[0])
        return;
    int sig = sim_signal_find(hi->signal);
    float x, y, w, h, c[4];
    hud_signal_banner_rect(hi->w, hi->h, &x, &y, &w, &h);
    hud_signal_color(sig, c);
    int big = hi->role == ROLE_OPERATOR;
    if (!big)
        h = 56;
    hud_rect(b, x, y, w, h, c);
    char name[sizeof hi->signal];
    memcpy(name, hi->signal, sizeof name);
    name[sizeof name - 1] = '\0';
    for (char *p = name; *p; p++)
        if (*p == '_')
            *p = ' ';
    int size = big ? 2 : 1;
    float tw = hud_text_width(b->font, size, name);
    if (tw > w - 20 && size > 1) { /* long names ("RAISE BOOM LOWER LOAD") step down a size */
        size = 1;
        tw = hud_text_width(b->font, size, name);
    }
    hud_text(b, size, x + (w - tw) * 0.5f, y + (size == 2 ? 62 : big ? 52 : 30), WHITE, name);
    char who[sizeof hi->signal_who + 24];
    snprintf(who, sizeof who, "%s%s", hi->signal_slowly ? "MOVE SLOWLY  -  " : "", hi->signal_who);
    tw = hud_text_width(b->font, 0, who);
    hud_text(b, 0, x + (w - tw) * 0.5f, y + h - 10, WHITE, who);
}

static void draw_messages(hud_batch *b, const hud_info *hi)
{
    float y = (float)hi->h - 18;
    for (int i = hi->n_msgs - 1; i >= 0; i--) {
        double age = hi->now - hi->msg_t[i];
        if (age > 15)
            continue;
        float a = age > 12 ? (float)((15 - age) / 3) : 1.0f;
        float c[4] = {hi->msg_rgb[i][0], hi->msg_rgb[i][1], hi->msg_rgb[i][2], a};
        float bg[4] = {0, 0, 0, 0.55f * a};
        float tw = hud_text_width(b->font, 1, hi->msg[i]);
        hud_rect(b, 8, y - 22, tw + 16, 30, bg);
        hud_text(b, 1, 16, y, c, hi->msg[i]);
        y -= 34;
    }
}

static void draw_status(hud_batch *b, const hud_info *hi)
{
    char net[160], snap[160], who[160];
    snprintf(net, sizeof net, "RTT %u ms  loss %.1f %%  delay %.0f ms", hi->rtt_ms,
             hi->link_loss_pct, hi->delay_ms);
    snprintf(snap, sizeof snap, "%.0f snap/s  drop %.1f %%  %.0f fps", hi->snap_rate, hi->loss_pct,
             hi->fps);
    snprintf(who, sizeof who, "%s  cam %s  %s", proto_role_name((proto_role)hi->role),
             hi->camera ? hi->camera : "-", hi->imperial ? "ft/lb" : "m/t");
    /* 330 px wide, wider only for a line that would not fit (a long name); right-aligned.
     * The lines are short enough that it stays 330 px: an opaque panel should hide as
     * little of the scene as it can in a small window. */
    float tw = hud_text_width(b->font, 0, net);
    float t2 = hud_text_width(b->font, 0, snap);
    tw = t2 > tw ? t2 : tw;
    t2 = hud_text_width(b->font, 0, who);
    tw = t2 > tw ? t2 : tw;
    for (int i = 0; i < hi->n_roster; i++) {
        float t = hud_text_width(b->font, 0, hi->roster[i]);
        tw = t > tw ? t : tw;
    }
    if (hi->status[0]) {
        float t = hud_text_width(b->font, 0, hi->status);
        tw = t > tw ? t : tw;
    }
    float pw = tw + 20 > 330 ? tw + 20 : 330;
    /* bottom right, above the help hint: the top centre belongs to the signal banner */
    float ph = 70 + 18.0f * (float)hi->n_roster + (hi->status[0] ? 18 : 0);
    float x = (float)hi->w - 12 - pw, y = (float)hi->h - 28 - ph;
    hud_backdrop(b, x, y, pw, ph, PANEL);
    hud_text(b, 0, x + 10, y + 20, WHITE, net);
    hud_text(b, 0, x + 10, y + 38, WHITE, snap);
    hud_text(b, 0, x + 10, y + 58, GREY, who);
    float yy = y + 76;
    for (int i = 0; i < hi->n_roster; i++, yy += 18)
        hud_text(b, 0, x + 10, yy, WHITE, hi->roster[i]);
    if (hi->status[0])
        hud_text(b, 0, x + 10, yy, GREY, hi->status);
}

static void draw_help(hud_batch *b, const hud_info *hi)
{
    const char *t = hi->help_text ? hi->help_text : "";
    int lines = 1;
    for (const char *p = t; *p; p++)
        lines += *p == '\n';
    float w = 640, h = 40 + 19.0f * (float)lines;
    float x = ((float)hi->w - w) * 0.5f, y = ((float)hi->h - h) * 0.5f;
    /* over the other panels and their texts: part of the overlay, not a backdrop */
    const float bg[4] = {0.02f, 0.03f, 0.05f, 0.88f};
    hud_rect(b, x, y, w, h, bg);
    char line[160];
    float yy = y + 28;
    while (*t) {
        size_t n = strcspn(t, "\n");
        size_t k = n < sizeof line - 1 ? n : sizeof line - 1;
        memcpy(line, t, k);
        line[k] = '\0';
        hud_text(b, 0, x + 20, yy, WHITE, line);
        yy += 19;
        t += n;
        if (*t)
            t++;
    }
}

void hud_draw(hud_batch *b, const hud_info *hi)
{
    hud_batch_clear(b);
    if (hi->role == ROLE_OPERATOR || hi->crane >= 0)
        draw_lmi(b, hi);
    draw_signal(b, hi);
    draw_messages(b, hi);
    draw_status(b, hi);
    if (hi->paused) {
        const float c[4] = {1, 0.9f, 0.2f, 1};
        float tw = hud_text_width(b->font, 2, "PAUSED");
        hud_text(b, 2, ((float)hi->w - tw) * 0.5f, (float)hi->h * 0.5f, c, "PAUSED");
    }
    if (hi->help)
        draw_help(b, hi);
    else
        hud_text(b, 0, (float)hi->w - 150, (float)hi->h - 10, GREY, "F1: help");
}
