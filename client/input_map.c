/*
 * input_map.c: what the keys and the gamepad do. The key map of a crane is built from its
 * family and its axis ids (seed 004's crawler map: W/S travel, A/D slew, I/O boom, K/L
 * rigging up/down, H/J rigging rotation, G halt; towers, gantries, knuckle booms and mobile
 * cranes get maps in the same spirit, docs/operating.md). The gamepad mapping comes from a
 * flat JSON object (data/input/gamepad.json) read by a small parser of its own, so cJSON
 * stays in the scenario loader alone. Hand-signal keys for signal persons are here too.
 */
#include "gfx_local.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int axis_by_names(const crane_def *c, const char *names, const int *used)
{
    char buf[128];
    snprintf(buf, sizeof buf, "%s", names);
    for (char *tok = strtok(buf, "|"); tok; tok = strtok(NULL, "|"))
        for (int i = 0; i < c->n_axes; i++)
            if (!used[i] && strcmp(c->axes[i].id, tok) == 0)
                return i;
    return -1;
}

typedef struct {
    int pos, neg;
    const char *names;
    const char *label;
} key_rule;

/* Per family: the first rule whose axis names match a free axis takes its keys. */
static const key_rule rules_tower[] = {{'A', 'D', "slew", "slew left / right"},
                                       {'W', 'S', "trolley", "trolley out / in"},
                                       {'L', 'K', "hoist", "hook down / up"},
                                       {'H', 'J', "rigging|rotator", "rigging rotation"},
                                       {0, 0, NULL, NULL}};
static const key_rule rules_crawler[] = {
    {'W', 'S', "travel", "travel forward / back"},     {'A', 'D', "slew", "slew left / right"},
    {'I', 'O', "luff|boom", "boom up / down"},         {'L', 'K', "hoist", "rigging down / up"},
    {'H', 'J', "rigging|rotator", "rigging rotation"}, {0, 0, NULL, NULL}};
static const key_rule rules_gantry[] = {{'W', 'S', "travel", "travel forward / back"},
                                        {'A', 'D', "trolley", "trolley left / right"},
                                        {'L', 'K', "hoist", "hook down / up"},
                                        {'H', 'J', "rigging|rotator", "rigging rotation"},
                                        {0, 0, NULL, NULL}};
static const key_rule rules_knuckle[] = {{'A', 'D', "slew", "slew left / right"},
                                         {'I', 'O', "main_boom|boom|luff", "main boom up / down"},
                                         {'T', 'Y', "knuckle|jib", "knuckle (jib) out / in"},
                                         {'L', 'K', "winch|hoist", "winch down / up"},
                                         {'H', 'J', "rigging|rotator", "rigging rotation"},
                                         {0, 0, NULL, NULL}};
static const key_rule rules_mobile[] = {{'W', 'S', "travel", "travel forward / back"},
                                        {'A', 'D', "slew", "slew left / right"},
                                        {'I', 'O', "luff|boom", "boom up / down"},
                                        {'T', 'Y', "telescope", "telescope extend / retract"},
                                        {'L', 'K', "hoist", "hook down / up"},
                                        {'H', 'J', "rigging|rotator", "rigging rotation"},
                                        {0, 0, NULL, NULL}};

/* Keys for axes no rule claimed, in order. */
static const int spare_keys[][2] = {{'N', 'M'}, {'V', 'B'}, {'R', 'F'}, {'Z', 'X'}};

static const char *kind_word(axis_kind k)
{
    return k == AXIS_REVOLUTE    ? "rotate"
           : k == AXIS_PRISMATIC ? "move"
           : k == AXIS_HOIST     ? "hoist"
                                 : "rotate";
}

/* The flat JSON mapping: {"key": "string" | number, ...}. Returns 0 or -1 with err. */
typedef struct {
    char key[32];
    char val[128];
} kv;

static int parse_flat_json(const char *text, kv *out, int max, int *n, char *err, size_t errlen)
{
    const char *p = text;
    *n = 0;
#define SKIP()                                                                                     \
    while (*p && isspace((unsigned char)*p))                                                       \
    p++
    SKIP();
    if (*p != '{') {
        snprintf(err, errlen, "byte %ld: expected '{'", (long)(p - text));
        return -1;
    }
    p++;
    for (;;) {
        SKIP();
        if (*p == '}')
            return 0;
        if (*p != '"') {
            snprintf(err, errlen, "byte %ld: expected a key string", (long)(p - text));
            return -1;
        }
        kv cur = {{0}, {0}};
        size_t k = 0;
        for (p++; *p && *p != '"'; p++)
            if (k + 1 < sizeof cur.key)
                cur.key[k++] = *p;
        if (*p != '"') {
            snprintf(err, errlen, "byte %ld: unterminated key", (long)(p - text));
            return -1;
        }
        p++;
        SKIP();
        if (*p != ':') {
            snprintf(err, errlen, "byte %ld: expected ':' after \"%s\"", (long)(p - text), cur.key);
            return -1;
        }
        p++;
        SKIP();
        k = 0;
        if (*p == '"') {
            for (p++; *p && *p != '"'; p++) {
                if (*p == '\\' && p[1])
                    p++;
                if (k + 1 < sizeof cur.val)
                    cur.val[k++] = *p;
            }
            if (*p != '"') {
                snprintf(err, errlen, "byte %ld: unterminated string", (long)(p - text));
                return -1;
            }
            p++;
        } else {
            while (*p && (isalnum((unsigned char)*p) || *p == '.' || *p == '-' || *p == '+'))
                if (k + 1 < sizeof cur.val)
                    cur.val[k++] = *p++;
                else
                    p++;
            if (k == 0) {
                snprintf(err, errlen, "byte %ld: expected a string or a number for \"%s\"",
                         (long)(p - text), cur.key);
                return -1;
            }
        }
        if (*n < max)
            out[(*n)++] = cur;
        SKIP();
        if (*p == ',') {
            p++;
            continue;
        }
        if (*p == '}')
            return 0;
        snprintf(err, errlen, "byte %ld: expected ',' or '}'", (long)(p - text));
        return -1;
    }
#undef SKIP
}

static const char *button_names[15] = {"a",     "b",  "x",  "y",  "lb",    "rb",   "back", "start",
                                       "guide", "ls", "rs", "up", "right", "down", "left"};

static int button_index(const char *name)
{
    for (int i = 0; i < 15; i++)
        if (strcmp(button_names[i], name) == 0)
            return i;
    return -1;
}

static void pad_defaults(kv *d, int *n)
{
    static const char *def[][2] = {{"deadzone", "0.15"},
                                   {"left_x", "-slew|trolley"},
                                   {"left_y", "-travel|trolley"},
                                   {"right_x", "-rigging|telescope|knuckle"},
                                   {"right_y", "-luff|main_boom|boom"},
                                   {"triggers", "hoist|winch"},
                                   {"halt", "b"},
                                   {"camera", "y"},
                                   {"units", "back"},
                                   {"heave", "x"},
                                   {"hoist_fast", "a"},
                                   {"config", "up"},
                                   {"lmi_bypass", "start"},
                                   {"horn", "rb"}};
    *n = (int)(sizeof def / sizeof def[0]);
    for (int i = 0; i < *n; i++) {
        snprintf(d[i].key, sizeof d[i].key, "%s", def[i][0]);
        snprintf(d[i].val, sizeof d[i].val, "%s", def[i][1]);
    }
}

void input_map_build(input_map *m, const scenario *s, int crane, const char *pad_path, char *err,
                     size_t errlen)
{
    memset(m, 0, sizeof *m);
    if (err && errlen)
        err[0] = '\0';
    for (int i = 0; i < 6; i++)
        m->pad_axis_for[i] = -1;
    m->pad_halt_button = m->pad_camera_button = m->pad_units_button = -1;
    m->pad_heave_button = m->pad_config_button = m->pad_fast_button = m->pad_bypass_button = -1;
    m->pad_horn_button = -1;
    if (!s || crane < 0 || crane >= s->n_cranes) {
        snprintf(m->help, sizeof m->help, "(no crane to drive in this role)\n");
        return;
    }
    const crane_def *c = &s->cranes[crane];
    const key_rule *rules = c->family == CRANE_TOWER     ? rules_tower
                            : c->family == CRANE_CRAWLER ? rules_crawler
                            : c->family == CRANE_GANTRY  ? rules_gantry
                            : c->family == CRANE_KNUCKLE ? rules_knuckle
                                                         : rules_mobile;
    m->has_heave = c->on_deck && s->deck.enabled;
    m->has_config = c->n_charts > 1;
    for (int a = 0; a < c->n_axes; a++)
        if (c->axes[a].kind == AXIS_HOIST && c->axes[a].v_max_fast > 0)
            m->has_fast = 1;
    int used[SIM_MAX_AXES] = {0};
    size_t hl = 0;
    hl += (size_t)snprintf(m->help + hl, sizeof m->help - hl, "Operator, %s (%s):\n", c->id,
                           c->model);
    for (const key_rule *r = rules; r->names; r++) {
        int a = axis_by_names(c, r->names, used);
        if (a < 0)
            continue;
        used[a] = 1;
        input_axis_key *k = &m->k[m->n++];
        k->key_pos = WK_LETTER(r->pos);
        k->key_neg = WK_LETTER(r->neg);
        k->axis = a;
        k->label = r->label;
        if (hl < sizeof m->help)
            hl += (size_t)snprintf(m->help + hl, sizeof m->help - hl, "  %c / %c   %-26s (%s)\n",
                                   r->pos, r->neg, r->label, c->axes[a].id);
    }
    int spare = 0;
    for (int a = 0; a < c->n_axes && spare < 4; a++) {
        if (used[a])
            continue;
        used[a] = 1;
        input_axis_key *k = &m->k[m->n++];
        k->key_pos = WK_LETTER(spare_keys[spare][0]);
        k->key_neg = WK_LETTER(spare_keys[spare][1]);
        k->axis = a;
        k->label = kind_word(c->axes[a].kind);
        if (hl < sizeof m->help)
            hl += (size_t)snprintf(m->help + hl, sizeof m->help - hl, "  %c / %c   %s %s + / -\n",
                                   spare_keys[spare][0], spare_keys[spare][1], k->label,
                                   c->axes[a].id);
        spare++;
    }
    if (hl < sizeof m->help)
        snprintf(m->help + hl, sizeof m->help - hl,
                 "  Shift     half speed (fine control)\n"
                 "%s%s%s"
                 "  F4        LMI key-switch bypass on / off (every client is told)\n"
                 "  Gamepad   sticks and triggers (data/input/gamepad.json)\n",
                 m->has_heave ? "  E         heave compensation off / crane / winch\n" : "",
                 m->has_fast ? "  Q         hoist gear slow / fast\n" : "",
                 m->has_config ? "  F3        configuration (load chart) base / alternate\n" : "");

    /* gamepad mapping */
    kv pairs[32];
    int n = 0;
    pad_defaults(pairs, &n);
    if (pad_path) {
        FILE *f = fopen(pad_path, "rb");
        char text[4096];
        size_t len = 0;
        if (f) {
            len = fread(text, 1, sizeof text - 1, f);
            fclose(f);
            text[len] = '\0';
            kv user[32];
            int un = 0;
            char perr[160];
            if (parse_flat_json(text, user, 32, &un, perr, sizeof perr) == 0) {
                memcpy(pairs, user, sizeof user[0] * (size_t)un);
                n = un;
            } else if (err) {
                snprintf(err, errlen, "%s: %s (using the built-in mapping)", pad_path, perr);
            }
        } else if (err) {
            snprintf(err, errlen, "%s: cannot open (using the built-in mapping)", pad_path);
        }
    }
    int pused[SIM_MAX_AXES] = {0};
    static const char *stick_keys[5] = {"left_x", "left_y", "right_x", "right_y", "triggers"};
    m->deadzone = 0.15f;
    for (int i = 0; i < n; i++) {
        if (strcmp(pairs[i].key, "deadzone") == 0) {
            double d = atof(pairs[i].val);
            m->deadzone = (float)(d >= 0 && d < 0.9 ? d : 0.15);
        } else if (strcmp(pairs[i].key, "halt") == 0) {
            m->pad_halt_button = button_index(pairs[i].val);
        } else if (strcmp(pairs[i].key, "camera") == 0) {
            m->pad_camera_button = button_index(pairs[i].val);
        } else if (strcmp(pairs[i].key, "units") == 0) {
            m->pad_units_button = button_index(pairs[i].val);
        } else if (strcmp(pairs[i].key, "heave") == 0) {
            m->pad_heave_button = button_index(pairs[i].val);
        } else if (strcmp(pairs[i].key, "hoist_fast") == 0) {
            m->pad_fast_button = button_index(pairs[i].val);
        } else if (strcmp(pairs[i].key, "config") == 0) {
            m->pad_config_button = button_index(pairs[i].val);
        } else if (strcmp(pairs[i].key, "lmi_bypass") == 0) {
            m->pad_bypass_button = button_index(pairs[i].val);
        } else if (strcmp(pairs[i].key, "horn") == 0) {
            m->pad_horn_button = button_index(pairs[i].val);
        }
    }
    /* the horn's button as the mapping has it (a file may move it or leave it out) */
    size_t hlen = strlen(m->help);
    if (m->pad_horn_button >= 0 && hlen < sizeof m->help) {
        char b[8];
        snprintf(b, sizeof b, "%s", button_names[m->pad_horn_button]);
        for (char *q = b; *q; q++)
            *q = (char)toupper((unsigned char)*q);
        snprintf(m->help + hlen, sizeof m->help - hlen, "  Pad %-5s the horn, while held\n", b);
    }
    for (int st = 0; st < 5; st++)
        for (int i = 0; i < n; i++)
            if (strcmp(pairs[i].key, stick_keys[st]) == 0) {
                const char *v = pairs[i].val;
                float sign = 1;
                if (*v == '-') {
                    sign = -1;
                    v++;
                }
                int a = axis_by_names(c, v, pused);
                if (a >= 0) {
                    pused[a] = 1;
                    m->pad_axis_for[st] = a;
                    m->pad_sign[st] = sign;
                }
            }
}

static float deadzone(float v, float dz)
{
    float a = fabsf(v);
    if (a <= dz)
        return 0;
    return (v > 0 ? 1.0f : -1.0f) * (a - dz) / (1.0f - dz);
}

void input_map_levers(const input_map *m, const win_input *in, crane_input *out)
{
    double scale = in->shift ? 0.5 : 1.0;
    for (int i = 0; i < m->n; i++) {
        const input_axis_key *k = &m->k[i];
        double v = 0;
        if (in->down[k->key_pos])
            v += 1;
        if (in->down[k->key_neg])
            v -= 1;
        out->lever[k->axis] = v * scale;
    }
    if (!in->gamepad)
        return;
    for (int st = 0; st < 5; st++) {
        int a = m->pad_axis_for[st];
        if (a < 0)
            continue;
        float v;
        if (st == 4) /* right trigger positive, left trigger negative; GLFW gives -1..1 */
            v = (in->pad_axes[5] + 1) * 0.5f - (in->pad_axes[4] + 1) * 0.5f;
        else
            v = in->pad_axes[st];
        v = deadzone(v, m->deadzone) * m->pad_sign[st];
        if (v != 0)
            out->lever[a] = v;
    }
}

/* One press of a selector: heave cycles off -> crane -> winch -> off; the others toggle. */
static uint32_t press(const input_map *m, int which, uint32_t sw)
{
    switch (which) {
    case 0:
        if (m->has_heave) {
            uint32_t mode = (sw & SIM_SW_HEAVE_MASK) >> SIM_SW_HEAVE_SHIFT;
            mode = (mode + 1) % 3;
            sw = (sw & ~SIM_SW_HEAVE_MASK) | (mode << SIM_SW_HEAVE_SHIFT);
        }
        break;
    case 1:
        if (m->has_fast)
            sw ^= SIM_SW_HOIST_FAST;
        break;
    case 2:
        if (m->has_config)
            sw ^= SIM_SW_CONFIG_ALT;
        break;
    case 3:
        sw ^= SIM_SW_LMI_BYPASS;
        break;
    }
    return sw;
}

uint32_t input_map_switch_key(const input_map *m, int key, uint32_t sw)
{
    static const int keys[4] = {WK_LETTER('E'), WK_LETTER('Q'), WK_F(3), WK_F(4)};
    for (int i = 0; i < 4; i++)
        if (key == keys[i])
            return press(m, i, sw);
    return sw;
}

uint32_t input_map_switch_pad(const input_map *m, const win_input *in, uint32_t sw)
{
    if (!in->gamepad)
        return sw;
    const int buttons[4] = {m->pad_heave_button, m->pad_fast_button, m->pad_config_button,
                            m->pad_bypass_button};
    for (int i = 0; i < 4; i++)
        if (buttons[i] >= 0 && in->pad_pressed[buttons[i]])
            sw = press(m, i, sw);
    if (m->pad_halt_button >= 0 && in->pad_pressed[m->pad_halt_button])
        sw ^= SIM_SW_HALT;
    return sw;
}

int input_map_horn(const input_map *m, const win_input *in)
{
    if (in->down[WK_SPACE])
        return 1;
    return in->gamepad && m->pad_horn_button >= 0 && in->pad_buttons[m->pad_horn_button];
}

/* Signal keys (docs/operating.md). Shift adds MOVE SLOWLY (handled by the caller). */
static const struct {
    int key;
    int signal;
} signal_keys[] = {
    {WK_SPACE, SIG_STOP},
    {WK_BACKSPACE, SIG_EMERGENCY_STOP},
    {'X', SIG_DOG_EVERYTHING},
    {'H', SIG_HOIST},
    {'L', SIG_LOWER},
    {'A', SIG_SWING_LEFT},
    {'D', SIG_SWING_RIGHT},
    {'R', SIG_RAISE_BOOM},
    {'F', SIG_LOWER_BOOM},
    {'T', SIG_RAISE_BOOM_LOWER_LOAD},
    {'G', SIG_LOWER_BOOM_RAISE_LOAD},
    {'E', SIG_EXTEND_BOOM},
    {'Q', SIG_RETRACT_BOOM},
    {'I', SIG_TROLLEY_IN},
    {'O', SIG_TROLLEY_OUT},
    {'W', SIG_TRAVEL},
    {'M', SIG_USE_MAIN_HOIST},
    {'N', SIG_USE_WHIPLINE},
};

int input_signal_for_key(int key)
{
    for (size_t i = 0; i < sizeof signal_keys / sizeof signal_keys[0]; i++)
        if (signal_keys[i].key == key)
            return signal_keys[i].signal;
    return -1;
}

#define R_ALL                                                                                      \
    ((1u << ROLE_OPERATOR) | (1u << ROLE_SIGNAL) | (1u << ROLE_INSTRUCTOR) | (1u << ROLE_OBSERVER))
#define R_OP (1u << ROLE_OPERATOR)
#define R_IN (1u << ROLE_INSTRUCTOR)
#define R_SIG (1u << ROLE_SIGNAL)
#define R_NOSIG (R_ALL & ~(1u << ROLE_SIGNAL))

/* Every key press the window handles (win_app.c dispatches on the action) and the held keys
 * it reads (IA_NONE: listed for the help). Rows are matched in order: a Shift row before the
 * same key's plain one; an instructor's replay rows before the live ones. */
static const input_binding bindings[] = {
    /* an instructor in a replay (protocol.md 4.9) */
    {'P', 'P', IB_REPLAY, R_IN, IA_R_PLAY, "play / pause the replay (at the end: from the start)"},
    {WK_SPACE, WK_SPACE, IB_REPLAY, R_IN, IA_R_PLAY, "play / pause the replay"},
    {WK_RIGHT, WK_LEFT, IB_REPLAY, R_IN, IA_R_SEEK,
     "seek -/+ 10 s, with Shift 60 s (the free camera: fly it)"},
    {WK_HOME, WK_END, IB_REPLAY, R_IN, IA_R_ENDS, "the first / last step"},
    {WK_MINUS, WK_MINUS, IB_REPLAY, R_IN, IA_R_SPEED, "replay speed half (down to 0.25x)"},
    {WK_EQUAL, WK_EQUAL, IB_REPLAY, R_IN, IA_R_SPEED, "replay speed double (up to 16x)"},
    {'S', 'S', IB_REPLAY, R_IN, IA_R_STEP, "one physics step (paused)"},
    {'N', 'N', IB_REPLAY, R_IN, IA_R_MARK, "next timeline mark"},
    {'B', 'B', IB_REPLAY, R_IN, IA_R_MARK, "previous timeline mark"},
    {'D', 'D', IB_REPLAY, R_IN, IA_R_DEDUCTIONS, "the deductions (Up/Down, Enter seeks, D closes)"},
    {WK_F1 + 8, WK_F1 + 8, IB_REPLAY, R_IN, IA_R_BRANCH,
     "twice within 2 s: branch a live session from here (paused)"},
    /* everyone */
    {WK_ESCAPE, WK_ESCAPE, 0, R_ALL, IA_QUIT, "quit (a polite disconnect)"},
    {WK_F1, WK_F1, 0, R_ALL, IA_HELP, "this help"},
    {WK_F1 + 1, WK_F1 + 1, 0, R_ALL, IA_LOG, "the whole message log / the newest three"},
    {WK_F1 + 9, WK_F1 + 9, 0, R_ALL, IA_BRIEF,
     "the task briefing (the task, the lift plan, distance to the target)"},
    {WK_BACKSLASH, WK_BACKSLASH, 0, R_ALL, IA_CHART,
     "the load chart: its rows, the current point marked, line pull"},
    {WK_F1 + 10, WK_F1 + 10, 0, R_ALL, IA_HOOK_CAM, "the hook camera (picture in the picture)"},
    {WK_END, WK_END, 0, R_ALL, IA_LOOK_HOOK,
     "cab: look at the hook block, and back along the boom"},
    {WK_HOME, WK_HOME, 0, R_ALL, IA_HEAD_HOME, "cab, vantage point: head straight ahead again"},
    {'U', 'U', 0, R_NOSIG, IA_UNITS, "metric / imperial"},
    {'C', 'C', IB_SHIFT, R_ALL, IA_CAMERA_PREV, "previous camera"},
    {'C', 'C', 0, R_ALL, IA_CAMERA_NEXT, "next camera"},
    {WK_1, WK_9, 0, R_ALL, IA_VANTAGE, "vantage point 1 - 9 of the scenario"},
    {WK_0, WK_0, 0, R_ALL, IA_FREE_CAM, "the free camera"},
    {WK_F1 + 11, WK_F1 + 11, 0, R_ALL, IA_SHOT, "screenshot to crane-shot-N.png"},
    {WK_UP, WK_DOWN, 0, R_ALL, IA_NONE,
     "free camera: fly (Shift+Up/Down: up/down); cab, vantage: turn the head"},
    {WK_RIGHT, WK_LEFT, 0, R_ALL, IA_NONE,
     "free camera: fly; raised vantage point: walk the edge (Shift: turn the head)"},
    /* operator (their levers and switches are their crane's map, above) */
    {'G', 'G', 0, R_OP, IA_HALT, "halt (dog everything) on / off"},
    {WK_SPACE, WK_SPACE, 0, R_OP, IA_NONE, "the horn, while held (--mute: no sound)"},
    /* signal person (their signals are the signal keys, above) */
    {WK_TAB, WK_TAB, 0, R_SIG, IA_SIGNAL_CRANE,
     "the crane the next signals go to: all, then each crane (two or more cranes)"},
    /* instructor, live */
    {'P', 'P', 0, R_IN, IA_PAUSE, "pause / resume"},
    {'R', 'R', IB_CTRL, R_IN, IA_RESET, "reset the session to its start"},
    {'E', 'E', IB_CTRL, R_IN, IA_END, "twice within 3 s: end the session for everyone in it"},
    {'H', 'H', 0, R_IN, IA_COLLAPSE, "collapse / show the LMI and status panels"},
    {'M', 'M', 0, R_IN, IA_MOVE_PANEL,
     "move the LMI panel: top right, bottom left, back (or drag it)"},
    {'L', 'L', 0, R_IN, IA_PICKER, "recordings: Up/Down choose, Enter open a replay, Esc close"},
    {WK_LBRACKET, WK_LBRACKET, 0, R_IN, IA_WIND_DOWN, "mean wind - 2 m/s"},
    {WK_RBRACKET, WK_RBRACKET, 0, R_IN, IA_WIND_UP, "mean wind + 2 m/s"},
    {WK_SEMICOLON, WK_SEMICOLON, 0, R_IN, IA_DIR_DOWN, "wind direction - 15 deg"},
    {WK_APOSTROPHE, WK_APOSTROPHE, 0, R_IN, IA_DIR_UP, "wind direction + 15 deg"},
    {WK_COMMA, WK_COMMA, 0, R_IN, IA_GUSTS, "gusts on / off"},
    {WK_PERIOD, WK_PERIOD, 0, R_IN, IA_TURBULENCE, "turbulence on / off"},
    {WK_SLASH, WK_SLASH, 0, R_IN, IA_GUST_NOW, "a discrete gust now"},
    /* with Ctrl the fault is announced to the crew; without, it is hidden from them */
    {WK_F1 + 4, WK_F1 + 6, IB_CTRL | IB_SHIFT, R_IN, IA_FAULT_SHIFT,
     "announced to the crew: LMI reads 15 % high, signals drop, slew brake slips"},
    {WK_F1 + 4, WK_F1 + 7, IB_CTRL, R_IN, IA_FAULT,
     "announced to the crew: hoist brake slips, slew jams, LMI fails, clear all"},
    {WK_F1 + 4, WK_F1 + 6, IB_SHIFT, R_IN, IA_FAULT_SHIFT,
     "faults, hidden from the crew: LMI reads 15 % high, signals drop, slew brake slips"},
    {WK_F1 + 4, WK_F1 + 7, 0, R_IN, IA_FAULT,
     "faults, hidden from the crew: hoist brake slips, slew jams, LMI fails, clear all"},
    {WK_TAB, WK_TAB, 0, R_IN, IA_NEXT_CRANE, "next crane in the LMI panel (and for faults)"},
    {WK_PAGE_UP, WK_PAGE_UP, 0, R_IN, IA_SESSION_UP, "the next listed session"},
    {WK_PAGE_DOWN, WK_PAGE_DOWN, 0, R_IN, IA_SESSION_DOWN, "the previous listed session"},
    {WK_ENTER, WK_ENTER, 0, R_IN, IA_JOIN, "observe the chosen session"},
};

const input_binding *input_bindings(int *n)
{
    *n = (int)(sizeof bindings / sizeof bindings[0]);
    return bindings;
}

static int in_range(const input_binding *b, int key)
{
    int lo = b->key < b->key_hi ? b->key : b->key_hi, hi = b->key < b->key_hi ? b->key_hi : b->key;
    /* a pair such as Right / Left is two keys, not the codes between them */
    if (b->key != b->key_hi && !(b->key >= WK_0 && b->key_hi <= WK_9) &&
        !(b->key >= WK_F1 && b->key_hi <= WK_F1 + 11))
        return key == b->key || key == b->key_hi;
    return key >= lo && key <= hi;
}

int input_action_for_key(int key, int shift, int ctrl, int role, int replay,
                         const input_binding **binding)
{
    int n;
    const input_binding *t = input_bindings(&n);
    for (int pass = replay ? 0 : 1; pass < 2; pass++)
        for (int i = 0; i < n; i++) {
            const input_binding *b = &t[i];
            if (((b->flags & IB_REPLAY) != 0) != (pass == 0) || role < 0 || role > 31 ||
                !(b->roles & (1u << role)) || !in_range(b, key))
                continue;
            if (((b->flags & IB_CTRL) != 0) != (ctrl != 0) || ((b->flags & IB_SHIFT) && !shift))
                continue;
            if (binding)
                *binding = b;
            return b->action;
        }
    if (binding)
        *binding = NULL;
    return IA_NONE;
}

const char *input_key_name(int key)
{
    static const struct {
        int key;
        const char *name;
    } named[] = {{WK_SPACE, "Space"},  {WK_APOSTROPHE, "'"}, {WK_COMMA, ","},
                 {WK_MINUS, "-"},      {WK_PERIOD, "."},     {WK_SLASH, "/"},
                 {WK_SEMICOLON, ";"},  {WK_EQUAL, "="},      {WK_LBRACKET, "["},
                 {WK_BACKSLASH, "\\"}, {WK_RBRACKET, "]"},   {WK_ESCAPE, "Esc"},
                 {WK_ENTER, "Enter"},  {WK_TAB, "Tab"},      {WK_BACKSPACE, "Backspace"},
                 {WK_RIGHT, "Right"},  {WK_LEFT, "Left"},    {WK_DOWN, "Down"},
                 {WK_UP, "Up"},        {WK_PAGE_UP, "PgUp"}, {WK_PAGE_DOWN, "PgDn"},
                 {WK_HOME, "Home"},    {WK_END, "End"}};
    static const char *const fkeys[12] = {"F1", "F2", "F3", "F4",  "F5",  "F6",
                                          "F7", "F8", "F9", "F10", "F11", "F12"};
    static const char *const chars[] = {"0", "1", "2", "3", "4", "5", "6", "7", "8", "9"};
    static const char *const letters[] = {"A", "B", "C", "D", "E", "F", "G", "H", "I",
                                          "J", "K", "L", "M", "N", "O", "P", "Q", "R",
                                          "S", "T", "U", "V", "W", "X", "Y", "Z"};
    for (size_t i = 0; i < sizeof named / sizeof named[0]; i++)
        if (named[i].key == key)
            return named[i].name;
    if (key >= WK_F1 && key < WK_F1 + 12)
        return fkeys[key - WK_F1];
    if (key >= WK_0 && key <= WK_9)
        return chars[key - WK_0];
    if (key >= WK_A && key < WK_A + 26)
        return letters[key - WK_A];
    return "?";
}

/* "Shift+F5 - F7", "Right / Left", "1 - 9", "Ctrl+R": a row's keys as the help writes them. */
static void binding_keys(const input_binding *b, char *out, size_t n)
{
    const char *mod = (b->flags & IB_CTRL) && (b->flags & IB_SHIFT) ? "Ctrl+Shift+"
                      : b->flags & IB_CTRL                          ? "Ctrl+"
                      : b->flags & IB_SHIFT                         ? "Shift+"
                                                                    : "";
    if (b->key == b->key_hi)
        snprintf(out, n, "%s%s", mod, input_key_name(b->key));
    else if ((b->key >= WK_0 && b->key_hi <= WK_9) || (b->key >= WK_F1 && b->key_hi <= WK_F1 + 11))
        snprintf(out, n, "%s%s - %s", mod, input_key_name(b->key), input_key_name(b->key_hi));
    else
        snprintf(out, n, "%s%s / %s", mod, input_key_name(b->key), input_key_name(b->key_hi));
}

#define HELP_APPEND(...)                                                                           \
    do {                                                                                           \
        if (len < n)                                                                               \
            len += (size_t)snprintf(out + len, n - len, __VA_ARGS__);                              \
    } while (0)

void input_help_build(char *out, size_t n, int role, const input_map *m)
{
    size_t len = 0;
    if (n == 0)
        return;
    out[0] = '\0';
    if (role == ROLE_OPERATOR && m)
        HELP_APPEND("%s", m->help);
    if (role == ROLE_SIGNAL) {
        HELP_APPEND("Signal person (OSHA 1926 Subpart CC App. A); Shift: MOVE SLOWLY:\n");
        size_t ns = sizeof signal_keys / sizeof signal_keys[0];
        for (size_t i = 0; i < ns; i++)
            HELP_APPEND("  %-9s %-26s%s", input_key_name(signal_keys[i].key),
                        sim_signal_name(signal_keys[i].signal),
                        i % 2 == 1 || i + 1 == ns ? "\n" : "");
    }
    int nb;
    const input_binding *t = input_bindings(&nb);
    static const char *const heads[3] = {"Instructor, in a replay:\n", "Everyone:\n", ""};
    static const int order[3] = {1, 2, 0}; /* everyone's, the role's, then the replay's */
    for (int oi = 0; oi < 3; oi++) {
        int part = order[oi];
        int first = 1;
        for (int i = 0; i < nb; i++) {
            const input_binding *b = &t[i];
            int is_replay = (b->flags & IB_REPLAY) != 0;
            int everyone = b->roles == R_ALL || b->roles == R_NOSIG;
            if (!(b->roles & (1u << role)) || (part == 0) != is_replay ||
                (part == 1) != (everyone && !is_replay))
                continue;
            if (first && part == 2)
                HELP_APPEND("%s:\n", role == ROLE_INSTRUCTOR ? "Instructor"
                                     : role == ROLE_SIGNAL   ? "Signal person"
                                                             : "Operator");
            else if (first)
                HELP_APPEND("%s", heads[part]);
            first = 0;
            char keys[40];
            binding_keys(b, keys, sizeof keys);
            HELP_APPEND("  %-14s %s\n", keys, b->what);
        }
    }
    HELP_APPEND(
        "  right mouse drag: look around (cab, vantage) or orbit (free, follow); wheel: zoom\n");
}
