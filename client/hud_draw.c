/*
 * hud_draw.c: the 2D layer. A batch of textured, coloured triangles in window pixels (y
 * down) that gfx_gl.c draws in one call over the scene: solid rectangles carry u < 0 (no
 * texture), text the baked glyphs. On top of it, the HUD panels: the load moment
 * indicator (the lines that mean something for the crane: radius or trolley, boom angle,
 * slew, hook height above the ground or the water, load, rated capacity; the capacity bar
 * green/yellow/red and the limiter's state in words; wind), the hand-signal banner, event
 * messages (the newest three, fading; F2 the whole log), connection quality and roster, the help
 * overlay; in a replay session the timeline along the bottom (the others move up above it), and the
 * instructor's recording picker. Fixed arrays, no allocation.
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
#define LMI_H_BASE 262.0f /* without the operator's switch rows */
#define LMI_SW_ROW_H 22.0f
#define LMI_SW_ROWS_MAX 2 /* four switch slots, two to a row */
#define TANDEM_W 250.0f

/* The operator's switch slots: LMI bypass (kept even while off, so the panel does not
 * change height when it is turned on), then heave, chart and hoist where the crane has
 * them; two to a row under the state row. */
static int switch_slots(const hud_info *hi)
{
    return hi->is_operator ? 1 + !!hi->has_heave + !!hi->has_config + !!hi->has_fast : 0;
}

static float lmi_h(const hud_info *hi)
{
    return LMI_H_BASE + LMI_SW_ROW_H * (float)((switch_slots(hi) + 1) / 2);
}

/* The LMI panel is drawn for an operator and for anyone following a crane. */
static int lmi_shown(const hud_info *hi)
{
    return hi->role == ROLE_OPERATOR || hi->crane >= 0;
}

void hud_capacity_bar_rect(int w, int h, float *x, float *y, float *bw, float *bh)
{
    (void)w;
    (void)h;
    *x = LMI_X + 14;
    *y = LMI_Y + 178;
    *bw = LMI_W - 28;
    *bh = 28;
}

/* The state row's baseline: under the bar, HALT on its left, the state word on its right. */
static float state_base(int w, int h)
{
    float bx, by, bw, bh;
    hud_capacity_bar_rect(w, h, &bx, &by, &bw, &bh);
    return by + bh + 26;
}

void hud_lmi_rows_rect(const hud_info *hi, float halt[4], float state[4], float slot[][4],
                       int *n_slots)
{
    float bx, by, bw, bh;
    hud_capacity_bar_rect(hi->w, hi->h, &bx, &by, &bw, &bh);
    float base = state_base(hi->w, hi->h);
    halt[0] = bx, halt[1] = base - 18, halt[2] = 80, halt[3] = 24;
    /* the state word right-aligned in the rest of the row; LMI FAILED's frame is within */
    state[0] = bx + 90, state[1] = base - 20, state[2] = bw - 90, state[3] = 26;
    *n_slots = switch_slots(hi);
    for (int i = 0; i < *n_slots; i++) {
        slot[i][0] = bx + (float)(i % 2) * bw * 0.5f;
        slot[i][1] = base + 8 + LMI_SW_ROW_H * (float)(i / 2);
        slot[i][2] = bw * 0.5f - 6;
        slot[i][3] = LMI_SW_ROW_H - 2;
    }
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

float hud_banner_line_y(int w, int h, int i)
{
    float x, y, bw, bh;
    hud_signal_banner_rect(w, h, &x, &y, &bw, &bh);
    return y + bh + 18 + 20 * (float)i;
}

/* Line i under the signal banner's place, centred on it, on a dark strip. */
static void banner_line(hud_batch *b, const hud_info *hi, int i, const float c[4], const char *s)
{
    float x, y, bw, bh;
    hud_signal_banner_rect(hi->w, hi->h, &x, &y, &bw, &bh);
    float tw = hud_text_width(b->font, 0, s), base = hud_banner_line_y(hi->w, hi->h, i);
    const float bg[4] = {0, 0, 0, 0.55f};
    hud_rect(b, x + (bw - tw) * 0.5f - 6, base - 14, tw + 12, 19, bg);
    hud_text(b, 0, x + (bw - tw) * 0.5f, base, c, s);
}

float hud_deduction_list_y(int w, int h)
{
    return hud_banner_line_y(w, h, HUD_BANNER_LINES - 1) + 34;
}

void hud_hook_label_rect(int x, int y, int w, int h, float *lx, float *ly, float *lw, float *lh)
{
    (void)h;
    *lx = (float)x - 3;
    *ly = (float)y - 22;
    *lw = (float)w + 6;
    *lh = 22;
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

int hud_lmi_state_of(int has_chart, int warning, int cutout, int bypassed, int failed)
{
    if (!has_chart)
        return HUD_LMI_NONE;
    if (failed)
        return HUD_LMI_FAILED;
    if (bypassed)
        return HUD_LMI_BYPASSED;
    if (cutout)
        return HUD_LMI_CUTOUT;
    return warning ? HUD_LMI_WARNING : HUD_LMI_NORMAL;
}

const char *hud_lmi_state_name(int state)
{
    switch (state) {
    case HUD_LMI_WARNING:
        return "WARNING";
    case HUD_LMI_CUTOUT:
        return "CUT-OUT";
    case HUD_LMI_BYPASSED:
        return "BYPASSED";
    case HUD_LMI_FAILED:
        return "LMI FAILED";
    case HUD_LMI_NONE:
        return "NO LOAD CHART";
    default:
        return "NORMAL";
    }
}

void hud_lmi_bar_color(int state, double pct, float c[4])
{
    /* The band of the percentage, raised to the state's: the limiter's flags carry a 1 %
     * hysteresis and a braking margin, so a cut-out can stand at 98.5 % and a warning at
     * 89.5 %; the bar then takes the label's colour. */
    double p = pct;
    if (state == HUD_LMI_CUTOUT && p < 100)
        p = 100;
    if (state == HUD_LMI_WARNING && p < 90)
        p = 90;
    hud_capacity_color(p, c);
}

/* Text with a dark outline: readable over the green, yellow and red fill and over the
 * bar's dark empty part alike. */
static void text_outlined(hud_batch *b, int size, float x, float y, const float c[4], const char *s)
{
    const float dark[4] = {0, 0, 0, 0.9f};
    static const float off[8][2] = {{-1, 0},  {1, 0}, {0, -1}, {0, 1},
                                    {-1, -1}, {1, 1}, {-1, 1}, {1, -1}};
    for (int i = 0; i < 8; i++)
        hud_text(b, size, x + off[i][0], y + off[i][1], dark, s);
    hud_text(b, size, x, y, c, s);
}

/* The operator's switches, one slot each in the rows under the state row (never under the
 * state word, whose LMI FAILED frame would cover them): what their knobs are set to (the
 * server applies them; every client sees the change as a `switched` event). Only the
 * switches the crane has get a slot; the bypass's stays empty while it is off. */
static void hud_switch_lines(hud_batch *b, const hud_info *hi)
{
    float halt[4], state[4], slot[4][4];
    int n = 0;
    hud_lmi_rows_rect(hi, halt, state, slot, &n);
    if (n == 0)
        return;
    static const char *const heave[4] = {"OFF", "CRANE", "WINCH", "?"};
    const float red[4] = {1, 0.2f, 0.1f, 1}, cyan[4] = {0.4f, 0.9f, 1, 1};
    char t[4][96];
    const float *col[4];
    int k = 0;
    snprintf(t[k], sizeof t[k], "%s", (hi->switches & SIM_SW_LMI_BYPASS) ? "LMI BYPASS (F4)" : "");
    col[k++] = red;
    if (hi->has_heave) {
        snprintf(t[k], sizeof t[k], "HEAVE %s (E)",
                 heave[(hi->switches & SIM_SW_HEAVE_MASK) >> SIM_SW_HEAVE_SHIFT]);
        col[k++] = (hi->switches & SIM_SW_HEAVE_MASK) ? cyan : GREY;
    }
    if (hi->has_config) {
        snprintf(t[k], sizeof t[k], "CHART %s (F3)", hi->chart_id);
        col[k++] = (hi->switches & SIM_SW_CONFIG_ALT) ? cyan : GREY;
    }
    if (hi->has_fast) {
        snprintf(t[k], sizeof t[k], "HOIST %s (Q)",
                 (hi->switches & SIM_SW_HOIST_FAST) ? "FAST" : "SLOW");
        col[k++] = (hi->switches & SIM_SW_HOIST_FAST) ? cyan : GREY;
    }
    for (int i = 0; i < k && i < n; i++) {
        char fit[96];
        hud_fit_text(b->font, 0, fit, sizeof fit, t[i], slot[i][2]);
        hud_text(b, 0, slot[i][0], slot[i][1] + 16, col[i], fit);
    }
}

static void draw_lmi(hud_batch *b, const hud_info *hi)
{
    char v[64];
    hud_backdrop(b, LMI_X, LMI_Y, LMI_W, lmi_h(hi), PANEL);
    const crane_def *c = hi->scn && hi->crane >= 0 && hi->crane < hi->scn->n_cranes
                             ? &hi->scn->cranes[hi->crane]
                             : NULL;
    snprintf(v, sizeof v, "LMI  %s", c ? c->id : "-");
    hud_text(b, 1, LMI_X + 14, LMI_Y + 26, WHITE, v);
    /* The lines that mean something for this crane: a radius only where a slew axis
     * defines one (not a gantry), the trolley only where there is no radius (the tower
     * crane's radius is its trolley), the boom angle of a luffing boom, the slew angle. */
    char label[6][24], value[6][40];
    int n = 0;
    if (hi->has_radius) {
        snprintf(label[n], sizeof label[n], "RADIUS");
        fmt_len(value[n++], sizeof value[0], hi->radius_m, hi->imperial);
    } else if (hi->has_trolley) {
        snprintf(label[n], sizeof label[n], "TROLLEY");
        fmt_len(value[n++], sizeof value[0], hi->trolley_m, hi->imperial);
    }
    if (hi->has_boom) {
        snprintf(label[n], sizeof label[n], "BOOM ANGLE");
        snprintf(value[n++], sizeof value[0], "%.1f deg", hi->boom_deg);
    }
    if (hi->has_slew) {
        snprintf(label[n], sizeof label[n], "SLEW");
        snprintf(value[n++], sizeof value[0], "%.1f deg", hi->slew_deg);
    }
    snprintf(label[n], sizeof label[n], "HOOK ABOVE %s",
             hi->hook_ref && !strcmp(hi->hook_ref, "water") ? "WATER" : "GROUND");
    fmt_len(value[n++], sizeof value[0], hi->hook_z, hi->imperial);
    snprintf(label[n], sizeof label[n], "LOAD");
    fmt_mass(value[n++], sizeof value[0], hi->load_kg, hi->imperial);
    if (hi->has_chart) {
        snprintf(label[n], sizeof label[n], "RATED CAPACITY");
        fmt_mass(value[n++], sizeof value[0], hi->capacity_kg, hi->imperial);
    }
    float y = LMI_Y + 54, dy = n > 5 ? 20.0f : 24.0f;
    for (int i = 0; i < n; i++, y += dy)
        lmi_line(b, y, label[i], value[i]);

    float bx, by, bw, bh;
    hud_capacity_bar_rect(hi->w, hi->h, &bx, &by, &bw, &bh);
    const float back[4] = {0.2f, 0.2f, 0.22f, 1};
    hud_rect(b, bx, by, bw, bh, back);
    int state = hi->has_chart ? hi->lmi_state : HUD_LMI_NONE;
    if (state != HUD_LMI_NONE) {
        float col[4];
        hud_lmi_bar_color(state, hi->capacity_pct, col);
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
        text_outlined(b, 1, bx + 8, by + 21, WHITE, v);
    }
    /* the limiter's state in words, in the bar's colour (orange and white where it no
     * longer limits) */
    float sc[4] = {0.3f, 0.9f, 0.35f, 1};
    if (state == HUD_LMI_WARNING)
        sc[0] = 1, sc[1] = 0.85f, sc[2] = 0.05f;
    else if (state == HUD_LMI_CUTOUT)
        sc[0] = 1, sc[1] = 0.15f, sc[2] = 0.1f;
    else if (state == HUD_LMI_BYPASSED)
        sc[0] = 1, sc[1] = 0.55f, sc[2] = 0.1f;
    else if (state == HUD_LMI_FAILED || state == HUD_LMI_NONE)
        sc[0] = 0.95f, sc[1] = 0.95f, sc[2] = 0.95f;
    const char *word = hud_lmi_state_name(state);
    float ww = hud_text_width(b->font, 1, word), base = state_base(hi->w, hi->h);
    float halt_box[4], state_box[4], slots[4][4];
    int n_slots;
    hud_lmi_rows_rect(hi, halt_box, state_box, slots, &n_slots);
    if (state == HUD_LMI_FAILED) { /* out of service: a framed warning, not a reading */
        const float frame[4] = {0.55f, 0.1f, 0.55f, 1};
        hud_rect(b, state_box[0] + state_box[2] - ww - 12, state_box[1], ww + 12, state_box[3],
                 frame);
    }
    hud_text(b, 1, bx + bw - ww - 6, base, sc, word);
    if (hi->halt) {
        const float red[4] = {1, 0.2f, 0.1f, 1};
        hud_text(b, 0, halt_box[0], base - 2, red, hi->halt_key ? "HALT (G)" : "HALT");
    }
    hud_switch_lines(b, hi);
    /* where the wind comes from as a compass bearing (x east, y north; the wind's direction
     * is where it blows to, counter-clockwise from east) */
    double from = fmod(90.0 - (hi->wind_dir_rad * 57.29578 + 180.0) + 1440.0, 360.0);
    static const char *const card[8] = {"N", "NE", "E", "SE", "S", "SW", "W", "NW"};
    const char *cw = card[(int)floor(fmod(from + 22.5, 360.0) / 45.0) % 8];
    if (hi->imperial)
        snprintf(v, sizeof v, "WIND %.1f mph  from %s (%.0f deg)", hi->wind_mps * 2.23694, cw,
                 from);
    else
        snprintf(v, sizeof v, "WIND %.1f m/s  from %s (%.0f deg)", hi->wind_mps, cw, from);
    hud_text(b, 0, LMI_X + 14, LMI_Y + lmi_h(hi) - 12, GREY, v);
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

void hud_msg_add(hud_info *h, double now, const float rgb[3], const char *text)
{
    if (h->n_msgs > 0 && strcmp(h->msg[h->n_msgs - 1], text) == 0) {
        h->msg_count[h->n_msgs - 1]++; /* a repeat: one line with a count */
        h->msg_t[h->n_msgs - 1] = now;
        return;
    }
    if (h->n_msgs == HUD_MAX_MSGS) {
        memmove(h->msg[0], h->msg[1], sizeof h->msg[0] * (HUD_MAX_MSGS - 1));
        memmove(h->msg_t, h->msg_t + 1, sizeof h->msg_t[0] * (HUD_MAX_MSGS - 1));
        memmove(h->msg_rgb[0], h->msg_rgb[1], sizeof h->msg_rgb[0] * (HUD_MAX_MSGS - 1));
        memmove(h->msg_count, h->msg_count + 1, sizeof h->msg_count[0] * (HUD_MAX_MSGS - 1));
        h->n_msgs--;
    }
    snprintf(h->msg[h->n_msgs], sizeof h->msg[0], "%s", text);
    h->msg_t[h->n_msgs] = now;
    memcpy(h->msg_rgb[h->n_msgs], rgb, sizeof h->msg_rgb[0]);
    h->msg_count[h->n_msgs] = 1;
    h->n_msgs++;
}

/* One message line at baseline y with its background; a = opacity. */
static void message_line(hud_batch *b, const hud_info *hi, int i, float y, float a)
{
    char line[160];
    if (hi->msg_count[i] > 1)
        snprintf(line, sizeof line, "%s  (x%d)", hi->msg[i], hi->msg_count[i]);
    else
        snprintf(line, sizeof line, "%s", hi->msg[i]);
    float c[4] = {hi->msg_rgb[i][0], hi->msg_rgb[i][1], hi->msg_rgb[i][2], a};
    float bg[4] = {0, 0, 0, 0.55f * a};
    float tw = hud_text_width(b->font, 1, line);
    hud_rect(b, 8, y - 22, tw + 16, 30, bg);
    hud_text(b, 1, 16, y, c, line);
}

static void draw_messages(hud_batch *b, const hud_info *hi, float inset, float top)
{
    float y = (float)hi->h - 18 - inset;
    if (hi->log_open) { /* F2: the whole log, newest at the bottom, as far up as it fits */
        for (int i = hi->n_msgs - 1; i >= 0 && y - 22 >= top; i--, y -= 30)
            message_line(b, hi, i, y, 1.0f);
        return;
    }
    /* The newest three, each fading out over its last three seconds: an operator reads
     * them at a glance, and the log keeps the rest. */
    for (int i = hi->n_msgs - 1, shown = 0; i >= 0 && shown < HUD_SHOWN_MSGS; i--) {
        double age = hi->now - hi->msg_t[i];
        if (age > HUD_MSG_LIFE_S)
            break; /* older ones are older still */
        if (y - 22 < top)
            break; /* the oldest would cover the LMI panel */
        float a = age > HUD_MSG_LIFE_S - 3 ? (float)((HUD_MSG_LIFE_S - age) / 3) : 1.0f;
        message_line(b, hi, i, y, a);
        y -= 34;
        shown++;
    }
}

static void draw_status(hud_batch *b, const hud_info *hi, float inset)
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
    float x = (float)hi->w - 12 - pw, y = (float)hi->h - 28 - inset - ph;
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

/* The top of the left column under the LMI panel (or its collapsed line), at its home
 * place: where the tandem panel stacks in a narrow window, and the load chart after it. */
static float column_top(const hud_info *hi)
{
    if (hi->collapsed)
        return LMI_Y + 34;
    return lmi_shown(hi) ? LMI_Y + lmi_h(hi) + 8 : 8;
}

/* The tandem panel's lines (crane shares, then the load's tilt); 0 when there is no tandem
 * lift in view. */
static int tandem_lines(const hud_info *hi, char line[][96])
{
    cl_share sh;
    if (!hi->scn || !hi->view || cl_view_share(hi->scn, hi->view, &sh) != 0)
        return 0;
    int n = 0;
    for (int c = 0; c < hi->scn->n_cranes && c < SIM_MAX_CRANES; c++)
        snprintf(line[n++], 96, "crane %s  %6.1f kN  %5.1f %%", hi->scn->cranes[c].id,
                 sh.share_n[c] / 1000.0, sh.share_pct[c]);
    snprintf(line[n++], 96, "%s tilt %.1f deg", hi->scn->bodies[sh.load].id, sh.tilt_deg);
    return n;
}

int hud_tandem_rect(const hud_info *hi, float *x, float *y, float *w, float *h, int *stacked)
{
    char line[SIM_MAX_CRANES + 1][96];
    int n = tandem_lines(hi, line);
    *stacked = 0;
    if (n == 0)
        return 0;
    *w = TANDEM_W;
    *h = 12 + 18.0f * (float)n;
    float bx, by, bw, bh;
    hud_signal_banner_rect(hi->w, hi->h, &bx, &by, &bw, &bh);
    *x = (float)hi->w - 12 - TANDEM_W;
    *y = 8;
    if (*x < bx + bw + 16) { /* it would cover the banner's right end: under the LMI panel */
        *x = LMI_X;
        *y = column_top(hi);
        *stacked = 1;
    }
    return 1;
}

/* A tandem lift (a load on two or more cranes' hooks, cl_view_share()): each crane's share
 * of it in kN and % of its weight, and its tilt, for every role: top right, or in a window
 * too narrow for that beside the banner, in the left column (hud_tandem_rect). */
static void draw_tandem(hud_batch *b, const hud_info *hi)
{
    char line[SIM_MAX_CRANES + 1][96];
    int n = tandem_lines(hi, line), stacked;
    float x, y, pw, ph;
    if (n == 0 || !hud_tandem_rect(hi, &x, &y, &pw, &ph, &stacked))
        return;
    hud_backdrop(b, x, y, pw, ph, PANEL);
    for (int i = 0; i < n; i++)
        hud_text(b, 0, x + 10, y + 20 + 18.0f * (float)i, i < n - 1 ? WHITE : GREY, line[i]);
}

/* The timeline: a panel along the bottom, TL_H tall, TL_BOTTOM above the window's edge. */
#define TL_H 62.0f
#define TL_BOTTOM 8.0f
#define TL_SIDE 12.0f
/* How far the other bottom panels move up while it is drawn. */
#define TL_INSET (TL_H + TL_BOTTOM + 4.0f)

void hud_timeline_rect(int w, int h, float *x, float *y, float *bw, float *bh)
{
    float px = TL_SIDE, py = (float)h - TL_BOTTOM - TL_H;
    *x = px + 16;
    *y = py + 38;
    *bw = (float)w - 2 * TL_SIDE - 32;
    *bh = 12;
}

void hud_format_clock(char *out, size_t n, double s)
{
    long t = s > 0 ? (long)floor(s + 1e-6) : 0;
    if (t >= 3600)
        snprintf(out, n, "%ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
    else
        snprintf(out, n, "%ld:%02ld", t / 60, t % 60);
}

/* Mark colours by kind, and the order they are drawn in (later on top where they crowd). */
static const float MARK_COLLISION[4] = {0.90f, 0.08f, 0.06f, 1}; /* the capacity bar's red */
static const float MARK_WARNING[4] = {0.98f, 0.85f, 0.05f, 1};   /* its yellow */
static const float MARK_CUTOUT[4] = {GFX_COLOR_MARK, 1};         /* magenta */
static const float MARK_SIGNAL[4] = {0.10f, 0.45f, 1.00f, 1};    /* the banner's blue, lit */
static const float MARK_COMPLETE[4] = {0.10f, 0.80f, 0.15f, 1};  /* the capacity bar's green */
static const float MARK_FAULT[4] = {0.96f, 0.96f, 0.96f, 1};     /* faults, operator lost */
static const float MARK_OTHER[4] = {0.62f, 0.64f, 0.68f, 1};     /* wind, reset */

static const float *mark_color(int type, int *layer)
{
    switch (type) {
    case EV_COLLISION:
        *layer = 3;
        return MARK_COLLISION;
    case EV_OVERLOAD_CUTOUT:
        *layer = 3;
        return MARK_CUTOUT;
    case EV_COMPLETE:
        *layer = 3;
        return MARK_COMPLETE;
    case EV_OVERLOAD_WARNING:
        *layer = 2;
        return MARK_WARNING;
    case PEV_SIGNAL:
        *layer = 1;
        return MARK_SIGNAL;
    case PEV_FAULT:
    case PEV_OPERATOR_LOST:
        *layer = 1;
        return MARK_FAULT;
    default:
        *layer = 0;
        return MARK_OTHER;
    }
}

/* x of a step along the bar */
static float step_x(const hud_replay *r, double step, float bx, float bw)
{
    double span = r->last > r->first ? (double)(r->last - r->first) : 1.0;
    double f = (step - (double)r->first) / span;
    f = f < 0 ? 0 : f > 1 ? 1 : f;
    return bx + (float)(f * bw);
}

/* One legend entry (a swatch and its word); returns the width it took. */
static float legend_item(hud_batch *b, float x, float y, const float c[4], const char *word)
{
    hud_rect(b, x, y - 10, 4, 12, c);
    return 10 + hud_text(b, 0, x + 9, y, GREY, word) + 14;
}

static float legend_width(const hud_font *f)
{
    static const char *const words[] = {"collision", "LMI warning", "cut-out",
                                        "signal",    "complete",    "fault"};
    float w = 0;
    for (size_t i = 0; i < sizeof words / sizeof words[0]; i++)
        w += 10 + hud_text_width(f, 0, words[i]) + 14;
    return w;
}

static void draw_timeline(hud_batch *b, const hud_info *hi)
{
    const hud_replay *r = &hi->replay;
    float px = TL_SIDE, py = (float)hi->h - TL_BOTTOM - TL_H, pw = (float)hi->w - 2 * TL_SIDE;
    hud_backdrop(b, px, py, pw, TL_H, PANEL);
    float bx, by, bw, bh;
    hud_timeline_rect(hi->w, hi->h, &bx, &by, &bw, &bh);

    /* top row: REPLAY elapsed / total ... speed PLAYING|PAUSED */
    char now_s[24], total_s[24], line[96];
    hud_format_clock(now_s, sizeof now_s, r->step * r->dt);
    hud_format_clock(total_s, sizeof total_s, (double)r->last * r->dt);
    float ty = py + 25;
    float x = bx + hud_text(b, 0, bx, ty, GREY, "REPLAY") + 12;
    snprintf(line, sizeof line, "%s / %s", now_s, total_s);
    x += hud_text(b, 1, x, ty + 1, WHITE, line) + 18;
    const float play_c[4] = {0.3f, 1, 0.4f, 1}, pause_c[4] = {1, 0.9f, 0.2f, 1};
    const char *st = r->playing ? "PLAYING" : "PAUSED";
    float right = bx + bw - hud_text_width(b->font, 1, st);
    hud_text(b, 1, right, ty + 1, r->playing ? play_c : pause_c, st);
    if (r->speed >= 1)
        snprintf(line, sizeof line, "%.0fx", (double)r->speed);
    else
        snprintf(line, sizeof line, "%.2gx", (double)r->speed);
    right -= hud_text_width(b->font, 1, line) + 14;
    hud_text(b, 1, right, ty + 1, WHITE, line);
    right -= 18;

    /* between them: the divergence warning, else the marks' legend when it fits */
    const float red[4] = {1, 0.2f, 0.15f, 1};
    if (r->divergences > 0 || r->diverged) {
        if (r->diverged) {
            char at[24];
            hud_format_clock(at, sizeof at, (double)r->diverged_step * r->dt);
            snprintf(line, sizeof line, "REPLAY DIVERGED at %s (step %llu)", at,
                     (unsigned long long)r->diverged_step);
        } else {
            snprintf(line, sizeof line, "REPLAY DIVERGED (%u checks failed)",
                     (unsigned)r->divergences);
        }
        float tw = hud_text_width(b->font, 1, line);
        if (tw > right - x) { /* a small window: the short form */
            snprintf(line, sizeof line, "DIVERGED");
            tw = hud_text_width(b->font, 1, line);
        }
        hud_text(b, 1, x + (right - x - tw) * 0.5f, ty + 1, red, line);
    } else if (legend_width(b->font) <= right - x) {
        float lx = x + (right - x - legend_width(b->font)) * 0.5f;
        lx += legend_item(b, lx, ty - 1, MARK_COLLISION, "collision");
        lx += legend_item(b, lx, ty - 1, MARK_WARNING, "LMI warning");
        lx += legend_item(b, lx, ty - 1, MARK_CUTOUT, "cut-out");
        lx += legend_item(b, lx, ty - 1, MARK_SIGNAL, "signal");
        lx += legend_item(b, lx, ty - 1, MARK_COMPLETE, "complete");
        legend_item(b, lx, ty - 1, MARK_FAULT, "fault");
    }

    /* the bar: played part lighter, then the marks (by layer), then the playhead */
    const float track[4] = {0.26f, 0.28f, 0.32f, 1}, played[4] = {0.50f, 0.55f, 0.62f, 1};
    hud_rect(b, bx, by, bw, bh, track);
    float hx = step_x(r, r->step, bx, bw);
    hud_rect(b, bx, by, hx - bx, bh, played);
    const msg_replay_marks *m = r->marks;
    for (int layer = 0; m && layer < 4; layer++)
        for (int i = 0; i < m->n; i++) {
            int l;
            const float *c = mark_color(m->m[i].type, &l);
            if (l != layer)
                continue;
            float mx = floorf(step_x(r, (double)m->m[i].step, bx, bw));
            hud_rect(b, mx - 1, by - 5, 3, bh + 10, c);
        }
    if (r->diverged) {
        float dx = floorf(step_x(r, (double)r->diverged_step, bx, bw));
        hud_rect(b, dx - 4, by + bh + 6, 9, 4, red);
    }
    const float dark[4] = {0, 0, 0, 1};
    hx = floorf(hx);
    hud_rect(b, hx - 3, by - 9, 7, bh + 18, dark);
    hud_rect(b, hx - 1, by - 8, 3, bh + 16, WHITE);
    hud_rect(b, hx - 5, by - 12, 11, 4, WHITE);
}

static const char *result_name(int result)
{
    switch (result) {
    case 0:
        return "running";
    case 1:
        return "completed";
    case 2:
        return "not completed";
    case 3:
        return "incomplete";
    default:
        return "?";
    }
}

/* Text cut to fit width w (with "..." when cut) into out. */
void hud_fit_text(const hud_font *f, int size, char *out, size_t n, const char *s, float w)
{
    snprintf(out, n, "%s", s);
    size_t len = strlen(out);
    while (len > 0 && hud_text_width(f, size, out) > w) {
        out[--len] = '\0';
        if (len > 3)
            memcpy(out + len - 3, "...", 3);
    }
}

static void draw_picker(hud_batch *b, const hud_info *hi)
{
    const hud_picker *p = &hi->picker;
    int n = p->list && !p->waiting ? p->list->n : 0;
    float row_h = 22;
    int max_rows = (int)(((float)hi->h * 0.62f) / row_h);
    if (max_rows < 3)
        max_rows = 3;
    int rows = n < max_rows ? n : max_rows;
    float w = (float)hi->w - 40 < 680 ? (float)hi->w - 40 : 680;
    float h = 92 + row_h * (float)(rows > 0 ? rows : 1);
    float x = ((float)hi->w - w) * 0.5f, y = ((float)hi->h - h) * 0.4f;
    const float bg[4] = {0.02f, 0.03f, 0.05f, 0.97f};
    hud_rect(b, x, y, w, h, bg);
    hud_text(b, 1, x + 16, y + 30, WHITE, "Recordings");
    const char *keys = "Up/Down choose   Enter open   Esc close";
    hud_text(b, 0, x + w - 16 - hud_text_width(b->font, 0, keys), y + 28, GREY, keys);
    /* columns: id, scenario, start, duration, result */
    float cx[5] = {x + 16, x + 70, x + w * 0.50f, x + w * 0.72f, x + w * 0.83f};
    float yy = y + 56;
    hud_text(b, 0, cx[0], yy, GREY, "id");
    hud_text(b, 0, cx[1], yy, GREY, "scenario");
    hud_text(b, 0, cx[2], yy, GREY, "started");
    hud_text(b, 0, cx[3], yy, GREY, "length");
    hud_text(b, 0, cx[4], yy, GREY, "result");
    yy += row_h + 4;
    if (p->waiting || !p->list) {
        hud_text(b, 0, cx[0], yy, GREY, "asking the server for its recordings ...");
        return;
    }
    if (n == 0) {
        hud_text(b, 0, cx[0], yy, GREY, "no recordings in the server's catalog");
        return;
    }
    int sel = p->sel < 0 ? 0 : p->sel >= n ? n - 1 : p->sel;
    int first = sel >= rows ? sel - rows + 1 : 0; /* keep the selection in view */
    const float hl[4] = {0.10f, 0.30f, 0.60f, 0.9f};
    char v[128];
    for (int i = first; i < first + rows && i < n; i++, yy += row_h) {
        const float *c = i == sel ? WHITE : GREY;
        if (i == sel)
            hud_rect(b, x + 8, yy - 16, w - 16, row_h, hl);
        snprintf(v, sizeof v, "#%u", (unsigned)p->list->r[i].id);
        hud_text(b, 0, cx[0], yy, c, v);
        hud_fit_text(b->font, 0, v, sizeof v, p->list->r[i].scenario, cx[2] - cx[1] - 12);
        hud_text(b, 0, cx[1], yy, c, v);
        hud_text(b, 0, cx[2], yy, c, p->when[i]);
        hud_format_clock(v, sizeof v, (double)p->list->r[i].duration_s);
        hud_text(b, 0, cx[3], yy, c, p->list->r[i].result == 0 ? "-" : v);
        hud_text(b, 0, cx[4], yy, c, result_name(p->list->r[i].result));
    }
    if (n > rows) {
        snprintf(v, sizeof v, "%d of %d", sel + 1, n);
        hud_text(b, 0, x + w - 16 - hud_text_width(b->font, 0, v), y + h - 10, GREY, v);
    }
}

static void draw_help(hud_batch *b, const hud_info *hi)
{
    const char *t = hi->help_text ? hi->help_text : "";
    int lines = 1;
    for (const char *p = t; *p; p++)
        lines += *p == '\n';
    /* every key of the role: in two columns when one is taller than the window, and the
     * lines closer together when two are still too tall */
    int cols = 40 + 19.0f * (float)lines > (float)hi->h - 16 && hi->w >= 800 ? 2 : 1;
    int per_col = (lines + cols - 1) / cols;
    float lh = 19;
    if (40 + lh * (float)per_col > (float)hi->h - 16)
        lh = ((float)hi->h - 56) / (float)per_col < 12 ? 12 : ((float)hi->h - 56) / (float)per_col;
    float cw = cols == 2 ? ((float)hi->w - 40) * 0.5f : 640;
    float w = cw * (float)cols, h = 40 + lh * (float)per_col;
    float x = ((float)hi->w - w) * 0.5f, y = ((float)hi->h - h) * 0.5f;
    if (y < 8)
        y = 8;
    /* over the other panels and their texts: part of the overlay, not a backdrop */
    const float bg[4] = {0.02f, 0.03f, 0.05f, 0.88f};
    hud_rect(b, x, y, w, h, bg);
    char line[160];
    float yy = y + 28;
    int row = 0;
    while (*t) {
        size_t n = strcspn(t, "\n");
        size_t k = n < sizeof line - 1 ? n : sizeof line - 1;
        memcpy(line, t, k);
        line[k] = '\0';
        char cut[160];
        hud_fit_text(b->font, 0, cut, sizeof cut, line, cw - 28); /* a narrow column: "..." */
        hud_text(b, 0, x + 20 + cw * (float)(row / per_col), yy + lh * (float)(row % per_col),
                 WHITE, cut);
        row++;
        t += n;
        if (*t)
            t++;
    }
}

/* ------------------------------------------------------------------------------------------
 * The load chart panel (the \ key): the chart page of a real LMI. The rows of the chart in
 * use (the configuration the F3 knob selects, superlift or not), the row that rates the
 * current radius marked, and the readings that go with the point: radius or trolley, slew,
 * boom length, the hook's height above what is under it, line pull and parts of line.
 */

int hud_chart_row(const chart_def *ch, double r)
{
    /* the chart code's next-longer-radius rule (common/chart.c), row by row */
    for (int i = 0; i < ch->rows; i++)
        if (r <= ch->radius_m[i] + 1e-9)
            return i;
    return -1;
}

static const chart_def *chart_of(const hud_info *hi)
{
    if (!hi->scn || hi->crane < 0 || hi->crane >= hi->scn->n_cranes)
        return NULL;
    const crane_def *c = &hi->scn->cranes[hi->crane];
    if (c->n_charts <= 0)
        return NULL;
    int k = hi->chartp.chart >= 0 && hi->chartp.chart < c->n_charts ? hi->chartp.chart : 0;
    return &c->charts[k];
}

/* The reading lines above the rows: label and value, only those the crane has. */
static int chart_readings(const hud_info *hi, char label[][28], char value[][40])
{
    int n = 0;
    const hud_chart *cp = &hi->chartp;
    if (hi->has_radius) {
        snprintf(label[n], 28, hi->has_trolley ? "TROLLEY RADIUS" : "RADIUS");
        fmt_len(value[n++], 40, hi->radius_m, hi->imperial);
    } else if (hi->has_trolley) {
        snprintf(label[n], 28, "TROLLEY");
        fmt_len(value[n++], 40, hi->trolley_m, hi->imperial);
    }
    if (hi->has_slew) {
        snprintf(label[n], 28, "SLEW");
        snprintf(value[n++], 40, "%.1f deg", hi->slew_deg);
    }
    if (hi->has_boom && cp->boom_len_m > 0) {
        snprintf(label[n], 28, "BOOM LENGTH");
        fmt_len(value[n++], 40, cp->boom_len_m, hi->imperial);
    }
    snprintf(label[n], 28, "HOOK ABOVE %.15s", cp->hook_over[0] ? cp->hook_over : "ground");
    fmt_len(value[n++], 40, cp->hook_above_m, hi->imperial);
    if (cp->parts > 0) {
        snprintf(label[n], 28, "LINE PULL, %d PART%s", cp->parts, cp->parts == 1 ? "" : "S");
        if (hi->imperial)
            snprintf(value[n++], 40, "%.0f lbf", cp->line_pull_n * 0.224809);
        else
            snprintf(value[n++], 40, "%.1f kN", cp->line_pull_n / 1000.0);
    }
    return n;
}

#define CHART_HEAD_H 56.0f

/* Where the load chart panel starts: under the LMI panel, and under the tandem panel when
 * that stands in the left column. */
static float chart_top(const hud_info *hi)
{
    float x, y, w, h;
    int stacked;
    if (hud_tandem_rect(hi, &x, &y, &w, &h, &stacked) && stacked)
        return y + h + 8;
    return column_top(hi);
}

/* The baseline of the first row line: under the heading, the readings and the column
 * heads of a panel that starts under the LMI panel. */
static float chart_y0(const hud_info *hi)
{
    char label[6][28], value[6][40];
    int nr = chart_readings(hi, label, value);
    return chart_top(hi) + CHART_HEAD_H + (float)nr * HUD_CHART_ROW_H + HUD_CHART_ROW_H + 8;
}

/* How many row lines fit above the window's bottom (at least 3, at most HUD_CHART_ROWS). */
static int chart_fit(const hud_info *hi)
{
    int fit = (int)floorf(((float)hi->h - 12 - chart_y0(hi)) / HUD_CHART_ROW_H);
    return fit < 3 ? 3 : fit > HUD_CHART_ROWS ? HUD_CHART_ROWS : fit;
}

int hud_chart_lines(const hud_info *hi, char rows[][48], int max, int *first, int *marked)
{
    *first = 0;
    *marked = -1;
    const chart_def *ch = chart_of(hi);
    if (!ch || ch->rows <= 0 || max <= 0)
        return 0;
    if (max > chart_fit(hi))
        max = chart_fit(hi); /* a small window: fewer rows, the marked one still in view */
    int row = hud_chart_row(ch, hi->radius_m);
    /* a window of max rows with the marked one in its upper middle (the longer radii that
     * come next when the load goes out matter more than the shorter ones) */
    int start = (row < 0 ? ch->rows : row) - max / 3;
    if (start > ch->rows - max)
        start = ch->rows - max;
    if (start < 0)
        start = 0;
    int n = ch->rows - start < max ? ch->rows - start : max;
    for (int i = 0; i < n; i++) {
        double r = ch->radius_m[start + i], kg = ch->capacity_kg[start + i];
        if (hi->imperial)
            snprintf(rows[i], 48, "%7.1f ft  %9.0f lb", r * 3.28084, kg * 2.20462);
        else
            snprintf(rows[i], 48, "%6.1f m  %8.2f t", r, kg / 1000.0);
    }
    *first = start;
    *marked = row >= start && row < start + n ? row - start : -1;
    return n;
}

void hud_chart_rect(const hud_info *hi, float *x, float *y, float *w, float *h, float *y0)
{
    char rows[HUD_CHART_ROWS][48];
    int first, marked;
    int nl = hud_chart_lines(hi, rows, HUD_CHART_ROWS, &first, &marked);
    *x = LMI_X;
    *y = chart_top(hi); /* under the LMI panel, which it goes with */
    *w = LMI_W;
    *y0 = chart_y0(hi);
    *h = *y0 - *y + (float)(nl > 0 ? nl : 1) * HUD_CHART_ROW_H + 4;
}

/* The panel under the LMI panel; returns its bottom edge. */
static float draw_chart(hud_batch *b, const hud_info *hi)
{
    float x, y, w, h, y0;
    hud_chart_rect(hi, &x, &y, &w, &h, &y0);
    float top = y;
    hud_backdrop(b, x, y, w, h, PANEL);
    const chart_def *ch = chart_of(hi);
    const crane_def *c = hi->scn && hi->crane >= 0 && hi->crane < hi->scn->n_cranes
                             ? &hi->scn->cranes[hi->crane]
                             : NULL;
    char v[96];
    snprintf(v, sizeof v, "LOAD CHART  %s", ch ? ch->id : "-");
    hud_text(b, 1, x + 14, y + 26, WHITE, v);
    hud_text(b, 0, x + w - 14 - hud_text_width(b->font, 0, "\\"), y + 24, GREY, "\\");
    if (c && ch)
        snprintf(v, sizeof v, "%s, chart %d of %d%s", c->id, hi->chartp.chart + 1, c->n_charts,
                 c->n_charts > 1 ? " (F3 switches)" : "");
    else
        snprintf(v, sizeof v, "%s: no load chart", c ? c->id : "-");
    hud_text(b, 0, x + 14, y + 44, GREY, v);
    char label[6][28], value[6][40];
    int nr = chart_readings(hi, label, value);
    float yy = y + CHART_HEAD_H + 10;
    for (int i = 0; i < nr; i++, yy += HUD_CHART_ROW_H) {
        hud_text(b, 0, x + 14, yy, GREY, label[i]);
        hud_text(b, 0, x + w - 14 - hud_text_width(b->font, 0, value[i]), yy, WHITE, value[i]);
    }
    char rows[HUD_CHART_ROWS][48];
    int first, marked;
    int n = hud_chart_lines(hi, rows, HUD_CHART_ROWS, &first, &marked);
    hud_text(b, 0, x + 34, y0 - HUD_CHART_ROW_H, GREY, "radius      rated");
    if (n == 0) {
        hud_text(b, 0, x + 34, y0, GREY, "-");
        return top + h;
    }
    /* the marked row in the LMI's band colour, so it reads like the bar above */
    const float band[4] = {0.10f, 0.30f, 0.60f, 1};
    for (int i = 0; i < n; i++) {
        float by = y0 + (float)i * HUD_CHART_ROW_H;
        if (i == marked) {
            hud_rect(b, x + 8, by - 14, w - 16, HUD_CHART_ROW_H, band);
            hud_text(b, 0, x + 14, by, WHITE, ">");
        }
        hud_text(b, 0, x + 34, by, i == marked ? WHITE : GREY, rows[i]);
    }
    if (marked < 0) {
        const float red[4] = {1, 0.2f, 0.1f, 1};
        hud_text(b, 0, x + 200, y0 - HUD_CHART_ROW_H, red, "beyond the chart");
    } else if (hi->has_chart) {
        snprintf(v, sizeof v, "%.1f %%", hi->capacity_pct);
        hud_text(b, 0, x + w - 14 - hud_text_width(b->font, 0, v),
                 y0 + (float)marked * HUD_CHART_ROW_H, WHITE, v);
    }
    return top + h;
}

/* The task briefing's numbers (docs/client.md, "Task briefing"): the lift plan is computed from the
 * scenario alone: the load's share (split evenly between the cranes with a chart when several carry
 * it), the hook blocks hung from crane c and its additional mass; the radius at the pick (the
 * load's start) and at the set point (the target), both measured from the crane's base position
 * (its slew axis); the critical point is the longer radius, read with the chart rule the LMI uses.
 */
void hud_briefing_fill(hud_briefing *br, const scenario *sc, const proto_view *v, int c, double t)
{
    br->task = sc->task;
    br->has_plan = br->has_target = 0;
    if (sc->n_targets == 0 || c < 0 || c >= sc->n_cranes)
        return;
    const target_def *tg = &sc->targets[0];
    int b = tg->load;
    if (b < 0 || b >= sc->n_bodies || b >= v->n_bodies)
        return;
    const crane_def *cd = &sc->cranes[c];
    int charted = 0;
    for (int i = 0; i < sc->n_cranes; i++)
        charted += sc->cranes[i].n_charts > 0;
    double kg = sc->bodies[b].mass_kg / (charted > 1 ? charted : 1) + cd->additional_mass_kg;
    for (int i = 0; i < sc->n_ropes; i++) /* the hook blocks on this crane's hoist ropes */
        if (sc->ropes[i].kind == ROPE_HOIST && sc->ropes[i].crane == c &&
            sc->ropes[i].bottom.kind == END_BODY)
            kg += sc->bodies[sc->ropes[i].bottom.a].mass_kg;
    br->load_kg = kg;
    vec3 base = cd->position, pick = sc->bodies[b].position;
    br->pick_r = hypot(pick.x - base.x, pick.y - base.y);
    br->set_r = hypot(tg->position.x - base.x, tg->position.y - base.y);
    br->crit_r = fmax(br->pick_r, br->set_r);
    br->has_plan = cd->n_charts > 0;
    br->crit_cap_kg = br->has_plan ? sim_chart_capacity(cd, br->crit_r) : 0;
    br->crit_pct = br->crit_cap_kg > 0 ? 100.0 * kg / br->crit_cap_kg : 0;
    br->has_target = 1;
    br->tol_m = tg->pos_tol_m;
    br->tol_deg = tg->yaw_tol_rad * (180.0 / 3.14159265358979323846);
    vec3 x = v->x[b];
    br->moving = hypot(x.x - pick.x, hypot(x.y - pick.y, x.z - pick.z)) > 0.2;
    /* a target on the vessel's deck is where the deck has it now, as its pad is drawn */
    vec3 at = tg->position;
    if (tg->on_deck && sc->deck.enabled) {
        xform dk = sim_kin_deck_at(sc, t);
        at = gfx_xapply(&dk, at);
    }
    br->dist_m = hypot(x.x - at.x, x.y - at.y);
    br->dz_m = x.z - at.z;
    quat q = v->q_body[b];
    double yaw = atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z));
    double e = fmod(yaw - tg->yaw, 3.14159265358979323846); /* a box is the same turned 180 */
    if (e > 3.14159265358979323846 / 2)
        e -= 3.14159265358979323846;
    if (e < -3.14159265358979323846 / 2)
        e += 3.14159265358979323846;
    br->yaw_err_deg = e * (180.0 / 3.14159265358979323846);
}

#define BRIEF_W 330.0f

/* Writes s word-wrapped to width w at size 0 from baseline y, line height lh; returns the
 * y after the last line. Draws nothing when b is NULL (measuring). */
static float wrap_text(hud_batch *b, const hud_font *f, float x, float y, float w, float lh,
                       const float c[4], const char *s)
{
    char line[160];
    while (*s) {
        size_t n = 0, last_space = 0;
        line[0] = '\0';
        while (s[n] && n < sizeof line - 1) {
            memcpy(line, s, n + 1);
            line[n + 1] = '\0';
            if (hud_text_width(f, 0, line) > w)
                break;
            if (s[n] == ' ')
                last_space = n;
            n++;
        }
        size_t take = s[n] && last_space > 0 ? last_space : n;
        if (take == 0)
            take = 1;
        memcpy(line, s, take);
        line[take] = '\0';
        if (b)
            hud_text(b, 0, x, y, c, line);
        y += lh;
        s += take;
        while (*s == ' ')
            s++;
    }
    return y;
}

/* The task briefing under the LMI panel (F10); returns its bottom edge. */
static float draw_briefing(hud_batch *b, const hud_info *hi, float top)
{
    const hud_briefing *br = &hi->brief;
    const float cyan[4] = {0.55f, 0.85f, 1.0f, 1};
    char v[96];
    float x = LMI_X, w = BRIEF_W, lh = 18;
    float text_h = wrap_text(NULL, b->font, 0, 0, w - 28, lh, WHITE, br->task[0] ? br->task : "-");
    float h = 38 + text_h + (br->has_plan ? 4 * lh + 8 : 0) + (br->has_target ? 3 * lh + 8 : 0) + 8;
    hud_rect(b, x, top, w, h, (const float[4]){PANEL[0], PANEL[1], PANEL[2], 0.94f});
    hud_text(b, 1, x + 14, top + 26, WHITE, "TASK");
    hud_text(b, 0, x + w - 14 - hud_text_width(b->font, 0, "F10"), top + 24, GREY, "F10");
    float y =
        wrap_text(b, b->font, x + 14, top + 48, w - 28, lh, WHITE, br->task[0] ? br->task : "-");
    if (br->has_plan) {
        y += 8;
        hud_text(b, 0, x + 14, y, cyan, "LIFT PLAN");
        y += lh;
        snprintf(v, sizeof v, "load with hook and rigging  %.2f t", br->load_kg / 1000.0);
        hud_text(b, 0, x + 14, y, WHITE, v);
        y += lh;
        snprintf(v, sizeof v, "radius  pick %.1f m  set %.1f m", br->pick_r, br->set_r);
        hud_text(b, 0, x + 14, y, WHITE, v);
        y += lh;
        snprintf(v, sizeof v, "critical %.1f m: %.1f t rated, %.1f %% of chart", br->crit_r,
                 br->crit_cap_kg / 1000.0, br->crit_pct);
        hud_text(b, 0, x + 14, y, br->crit_pct >= 90 ? (const float[4]){1, 0.85f, 0.05f, 1} : WHITE,
                 v);
        y += lh;
    }
    if (br->has_target) {
        y += 8;
        hud_text(b, 0, x + 14, y, cyan, br->moving ? "TO THE TARGET" : "TARGET");
        y += lh;
        if (br->moving) {
            snprintf(v, sizeof v, "distance %.2f m  (tolerance %.2f m)", br->dist_m, br->tol_m);
            hud_text(b, 0, x + 14, y,
                     br->dist_m <= br->tol_m ? (const float[4]){0.3f, 1, 0.4f, 1} : WHITE, v);
            y += lh;
            snprintf(v, sizeof v, "height %.2f m  heading %+.1f deg  (tol. %.0f)", br->dz_m,
                     br->yaw_err_deg, br->tol_deg);
            hud_text(b, 0, x + 14, y, WHITE, v);
        } else {
            snprintf(v, sizeof v, "within %.2f m, %.0f deg (ring, lines on the pad)", br->tol_m,
                     br->tol_deg);
            hud_text(b, 0, x + 14, y, WHITE, v);
            y += lh;
        }
    }
    return top + h;
}

/* The collapsed panels (the instructor's H): one line for the LMI at the top left, one for
 * the session at the bottom right, so the scene behind them (the pick-up area) shows. */
static void draw_collapsed(hud_batch *b, const hud_info *hi, int lmi, int status, float inset)
{
    char v[160];
    if (lmi) {
        const crane_def *c = hi->scn && hi->crane >= 0 && hi->crane < hi->scn->n_cranes
                                 ? &hi->scn->cranes[hi->crane]
                                 : NULL;
        snprintf(v, sizeof v, "LMI %s  %.1f %%  %s", c ? c->id : "-", hi->capacity_pct,
                 hud_lmi_state_name(hi->has_chart ? hi->lmi_state : HUD_LMI_NONE));
        float w = hud_text_width(b->font, 0, v) + 20;
        hud_backdrop(b, LMI_X, LMI_Y, w, 26, PANEL);
        hud_text(b, 0, LMI_X + 10, LMI_Y + 18, WHITE, v);
    }
    if (!status)
        return;
    const char *st = hi->status[0] ? hi->status : "H: panels";
    float w = hud_text_width(b->font, 0, st) + 20;
    float x = (float)hi->w - 12 - w, y = (float)hi->h - 28 - inset - 26;
    hud_backdrop(b, x, y, w, 26, PANEL);
    hud_text(b, 0, x + 10, y + 18, GREY, st);
}

void hud_lmi_panel_rect(const hud_info *hi, float *x, float *y, float *w, float *h)
{
    *x = LMI_X + hi->panel_dx;
    *y = LMI_Y + hi->panel_dy;
    *w = LMI_W;
    *h = hi->collapsed ? 26 : lmi_h(hi);
}

void hud_lmi_panel_next(int w, int h, float *dx, float *dy)
{
    const float places[3][2] = {
        {0, 0},
        {(float)w - 2 * LMI_X - LMI_W, 0},
        {0, (float)h - 2 * LMI_Y - LMI_H_BASE - LMI_SW_ROWS_MAX * LMI_SW_ROW_H - 60}};
    int near = 0;
    float best = 1e30f;
    for (int i = 0; i < 3; i++) {
        float d = fabsf(*dx - places[i][0]) + fabsf(*dy - places[i][1]);
        if (d < best)
            best = d, near = i;
    }
    *dx = places[(near + 1) % 3][0];
    *dy = places[(near + 1) % 3][1];
    hud_lmi_panel_clamp(w, h, dx, dy);
}

void hud_lmi_panel_clamp(int w, int h, float *dx, float *dy)
{
    float lo_x = 40 - LMI_X - LMI_W, hi_x = (float)w - 40 - LMI_X;
    float lo_y = -LMI_Y, hi_y = (float)h - 40 - LMI_Y;
    *dx = *dx < lo_x ? lo_x : *dx > hi_x ? hi_x : *dx;
    *dy = *dy < lo_y ? lo_y : *dy > hi_y ? hi_y : *dy;
}

/* Moves the vertices from (n, n_back) on by the panel's offset: the LMI panel and what
 * stacks under it are laid out at their own place and moved as one. */
static void move_since(hud_batch *b, int n, int n_back, float dx, float dy)
{
    for (int i = n; i < b->n; i++)
        b->v[i].x += dx, b->v[i].y += dy;
    for (int i = n_back; i < b->n_back; i++)
        b->back[i].x += dx, b->back[i].y += dy;
}

void hud_draw(hud_batch *b, const hud_info *hi)
{
    hud_batch_clear(b);
    int lmi = lmi_shown(hi);
    float inset = hi->replay.on ? TL_INSET : 0;
    int n0 = b->n, nb0 = b->n_back;
    if (hi->collapsed) {
        draw_collapsed(b, hi, lmi, 0, inset); /* the status line after the move, below */
        lmi = 0;
    } else if (lmi) {
        draw_lmi(b, hi);
    }
    float top = column_top(hi);
    float tan_x, tan_y, tan_w, tan_h;
    int stacked = 0;
    if (hud_tandem_rect(hi, &tan_x, &tan_y, &tan_w, &tan_h, &stacked) && stacked) {
        draw_tandem(b, hi); /* in the column, it moves with the panel */
        top = tan_y + tan_h + 8;
    }
    if (hi->chartp.open && lmi)
        top = draw_chart(b, hi) + 8;
    if (hi->brief.open)
        top = draw_briefing(b, hi, top) + 8;
    if (hi->panel_dx != 0 || hi->panel_dy != 0) {
        move_since(b, n0, nb0, hi->panel_dx, hi->panel_dy);
        /* the messages stay under the panel only while it is on their side, above them */
        top = hi->panel_dx > LMI_W || top + hi->panel_dy > (float)hi->h * 0.5f ? 8
                                                                               : top + hi->panel_dy;
    }
    if (hi->collapsed)
        draw_collapsed(b, hi, 0, 1, inset);
    draw_signal(b, hi);
    /* the lines under the banner's place: where a signal person's signals go, whose horn
     * sounds; each on a dark strip, as the messages are, readable over the sky */
    const float cyan[4] = {0.4f, 0.9f, 1, 1}, amber[4] = {1, 0.75f, 0.2f, 1};
    int line = 0;
    if (hi->signal_to[0])
        banner_line(b, hi, line++, cyan, hi->signal_to);
    if (hi->horn[0])
        banner_line(b, hi, line++, amber, hi->horn);
    if (!stacked)
        draw_tandem(b, hi);
    draw_messages(b, hi, inset, top);
    if (!hi->collapsed)
        draw_status(b, hi, inset);
    if (hi->replay.on)
        draw_timeline(b, hi); /* says PLAYING or PAUSED itself */
    else if (hi->paused) {
        const float c[4] = {1, 0.9f, 0.2f, 1};
        float tw = hud_text_width(b->font, 2, "PAUSED");
        hud_text(b, 2, ((float)hi->w - tw) * 0.5f, (float)hi->h * 0.5f, c, "PAUSED");
    }
    if (hi->inset[2] > 0) { /* the hook camera's frame; the picture is drawn into it after */
        const float frame[4] = {0.07f, 0.08f, 0.10f, 1};
        float lx, ly, lw, lh;
        hud_hook_label_rect(hi->inset[0], hi->inset[1], hi->inset[2], hi->inset[3], &lx, &ly, &lw,
                            &lh);
        hud_rect(b, lx, ly, lw, (float)hi->inset[3] + lh + 3, frame);
        hud_text(b, 0, lx + 7, ly + lh - 6, GREY, "HOOK CAMERA  F11");
    }
    if (hi->sig_inset[2] > 0) { /* the signal person's inset: frame and who it is */
        const float frame[4] = {0.07f, 0.08f, 0.10f, 1};
        float x = (float)hi->sig_inset[0], y = (float)hi->sig_inset[1], w = (float)hi->sig_inset[2],
              h = (float)hi->sig_inset[3];
        hud_rect(b, x - 3, y - 22, w + 6, h + 25, frame);
        hud_text(b, 0, x + 4, y - 6, GREY, "SIGNAL PERSON");
    }
    if (hi->picker.open)
        draw_picker(b, hi);
    if (hi->help)
        draw_help(b, hi);
    else
        hud_text(b, 0, (float)hi->w - 150, (float)hi->h - 10 - inset, GREY, "F1: help");
}
