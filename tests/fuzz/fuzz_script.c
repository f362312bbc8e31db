/*
 * fuzz_script.c: libFuzzer target for the input-script parser (common/script.c). Any byte
 * string must either be refused with SIM_ESCRIPT and a terminated "name:LINE: ..." message,
 * or parse into commands whose times ascend and whose ids resolve; playing a parsed script
 * forwards, then rewound, must give finite levers in [-1, 1] and must not depend on how
 * often play is called. The scenario is a small embedded JSON text loaded once.
 */
#include "sim.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* Two cranes (ids tc1 and tc2; axes slew, trolley, hoist), two charts on tc1. */
static const char scenario_json[] =
    "{\"name\": \"fuzz site\", \"physics\": {\"dt\": 0.004166666666666667},"
    " \"cranes\": ["
    "  {\"id\": \"tc1\", \"position\": [0, 0, 0], \"chart\": \"main\", \"definition\": {"
    "    \"model\": \"fuzz tower\", \"family\": \"tower\", \"base_offset\": [0, 0, 30],"
    "    \"axes\": ["
    "     {\"id\": \"slew\", \"kind\": \"revolute\","
    "      \"dh\": {\"a\": 0, \"alpha_deg\": 0, \"d\": 0, \"theta_deg\": 0},"
    "      \"min\": -360, \"max\": 360, \"v_max\": 4, \"a_max\": 1, \"moment_sign\": 0},"
    "     {\"id\": \"trolley\", \"kind\": \"prismatic\","
    "      \"dh\": {\"a\": 0, \"alpha_deg\": -90, \"d\": 0, \"theta_deg\": 0},"
    "      \"min\": 3, \"max\": 40, \"v_max\": 1, \"a_max\": 0.5, \"initial\": 15,"
    "      \"moment_sign\": 1},"
    "     {\"id\": \"hoist\", \"kind\": \"hoist\", \"min\": 1, \"max\": 40, \"v_max\": 1,"
    "      \"a_max\": 0.5, \"moment_sign\": -1}],"
    "    \"tips\": [{\"id\": \"trolley\", \"frame\": \"trolley\", \"offset\": [0, 1, 0]}],"
    "    \"radius_axis\": \"slew\","
    "    \"charts\": [{\"id\": \"main\", \"rows\": [[20, 5000], [40, 2500]]},"
    "                {\"id\": \"reduced\", \"rows\": [[20, 3000], [40, 1500]]}]}},"
    "  {\"id\": \"tc2\", \"position\": [60, 0, 0], \"definition\": {"
    "    \"model\": \"fuzz tower\", \"family\": \"tower\", \"base_offset\": [0, 0, 30],"
    "    \"axes\": ["
    "     {\"id\": \"slew\", \"kind\": \"revolute\","
    "      \"dh\": {\"a\": 0, \"alpha_deg\": 0, \"d\": 0, \"theta_deg\": 0},"
    "      \"min\": -360, \"max\": 360, \"v_max\": 4, \"a_max\": 1, \"moment_sign\": 0},"
    "     {\"id\": \"hoist\", \"kind\": \"hoist\", \"min\": 1, \"max\": 40, \"v_max\": 1,"
    "      \"a_max\": 0.5, \"moment_sign\": -1}],"
    "    \"tips\": [{\"id\": \"tip\", \"frame\": \"slew\", \"offset\": [0, 15, 0]}],"
    "    \"radius_axis\": \"slew\"}}],"
    " \"hooks\": [{\"id\": \"hook1\", \"crane\": \"tc1\", \"mass_kg\": 200, \"radius_m\": 0.3,"
    "   \"position\": [0, 15, 20]}],"
    " \"ropes\": [{\"id\": \"hoist1\", \"kind\": \"hoist\","
    "   \"top\": {\"crane\": \"tc1\", \"tip\": \"trolley\"}, \"bottom\": {\"body\": \"hook1\"},"
    "   \"hoist\": \"hoist\", \"falls\": 2, \"ea_n\": 1.0e7}]"
    "}";

static int check_inputs(const world_inputs *in)
{
    for (int c = 0; c < SIM_MAX_CRANES; c++)
        for (int a = 0; a < SIM_MAX_AXES; a++) {
            double v = in->crane[c].lever[a];
            if (!isfinite(v) || v < -1.0 || v > 1.0)
                return -1;
        }
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    /* Loaded once: the target is the script parser, not the scenario loader. */
    static scenario *s;
    static world *w;
    if (!s) {
        char lerr[256];
        s = malloc(sizeof *s);
        if (!s || scenario_load_string(s, scenario_json, strlen(scenario_json), "fuzz.json", NULL,
                                       NULL, 0, NULL, lerr, sizeof lerr) != 0)
            abort();
        w = world_create(s);
        if (!w)
            abort();
    }

    script a, b;
    char err[128];
    memset(err, 'x', sizeof err);
    int rc = script_parse(&a, (const char *)data, size, "fuzz.script", s, err, sizeof err);
    if (memchr(err, '\0', sizeof err) == NULL)
        abort();
    if (rc != 0) {
        if (rc != SIM_ESCRIPT && rc != SIM_ENOMEM)
            abort();
        if (strncmp(err, "fuzz.script:", 12) != 0)
            abort();
        return 0;
    }
    for (int i = 1; i < a.n; i++)
        if (!(a.cmd[i].t >= a.cmd[i - 1].t))
            abort();
    if (script_parse(&b, (const char *)data, size, "fuzz.script", s, err, sizeof err) != 0)
        abort();

    /* a is played every step, b every 0.1 s; at b's times both must agree bit for bit. */
    world_reset(w);
    double t_end = a.n ? a.cmd[a.n - 1].t + 1.0 : 1.0;
    if (t_end > 20.0) /* keeps the fuzzer fast; the rest is covered by the 1e9 jump below */
        t_end = 20.0;
    world_inputs ia, ib;
    script_cmd sig[8];
    memset(&ia, 0, sizeof ia);
    memset(&ib, 0, sizeof ib);
    for (int k = 0; k / 240.0 <= t_end; k++) {
        double t = k / 240.0;
        int n = script_play(&a, t, &ia, w, sig, 8);
        if (n < 0 || n > 8 || check_inputs(&ia))
            abort();
        if (k % 24 == 0) {
            script_play(&b, t, &ib, NULL, NULL, 0);
            if (memcmp(&ia, &ib, sizeof ia) != 0)
                abort();
        }
    }
    /* Back to the start and beyond the end. */
    script_play(&a, 0.0, &ia, NULL, NULL, 0);
    if (check_inputs(&ia))
        abort();
    script_play(&a, 1e9, &ia, NULL, NULL, 0);
    script_play(&b, 1e9, &ib, NULL, NULL, 0);
    if (check_inputs(&ia) || memcmp(&ia, &ib, sizeof ia) != 0 || a.ended != b.ended)
        abort();
    script_free(&a);
    script_free(&b);
    return 0;
}
