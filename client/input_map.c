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
                                   {"lmi_bypass", "start"}};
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
        snprintf(
            m->help + hl, sizeof m->help - hl,
            "  Shift     half speed (fine control)\n  G         halt (dog everything) on / off\n"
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
        }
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

const char *input_help_signal(void)
{
    return "Signal person (OSHA 1926 Subpart CC App. A); hold Shift for MOVE SLOWLY:\n"
           "  Space STOP       Backspace EMERGENCY STOP    X DOG EVERYTHING\n"
           "  H HOIST          L LOWER                     A / D SWING LEFT / RIGHT\n"
           "  R RAISE BOOM     F LOWER BOOM                W TRAVEL\n"
           "  T RAISE BOOM AND LOWER LOAD     G LOWER BOOM AND RAISE LOAD\n"
           "  E EXTEND BOOM    Q RETRACT BOOM              O / I TROLLEY OUT / IN\n"
           "  M USE MAIN HOIST N USE WHIPLINE\n";
}

const char *input_help_instructor(void)
{
    return "Instructor:\n"
           "  P pause / resume       Ctrl+R reset         [ / ] wind -/+ 2 m/s\n"
           "  ; / ' wind direction -/+ 15 deg             ,  gusts on / off\n"
           "  F5 hoist brake slips   F6 slew jam          F7 LMI failure   F8 clear faults\n"
           "  Shift+F5 LMI reads 15 % high  Shift+F6 signals drop  Shift+F7 slew brake slips\n"
           "  faults are hidden from the crew; with Ctrl (Ctrl+F5, Ctrl+Shift+F5, ...) announced\n"
           "  . turbulence on / off  / a gust now\n"
           "  PgUp / PgDn choose a session, Enter join it as observer\n"
           "  L recordings: Up / Down choose, Enter open as a replay, Esc close\n"
           "Replay (the timeline at the bottom):\n"
           "  P or Space play / pause   Home / End first / last step\n"
           "  Left / Right seek -/+ 10 s, Shift: 60 s (in the free camera they fly it)\n"
           "  - / = speed half / double (0.25x - 16x)   S one physics step (paused)\n"
           "  N / B next / previous timeline mark   click the bar: seek there\n"
           "  F9 twice within 2 s: branch a live session from here (paused)\n";
}

const char *input_help_common(void)
{
    return "Everyone:\n"
           "  C next camera, Shift+C previous, 1-9 vantage points, 0 free camera\n"
           "  right mouse drag: look around (cab, vantage) or orbit (free, follow)\n"
           "  wheel: zoom (free, follow)   arrows: fly the free camera (Shift+Up/Down: up/down)\n"
           "  U metric / imperial   F1 this help   F12 screenshot   Esc quit\n";
}
