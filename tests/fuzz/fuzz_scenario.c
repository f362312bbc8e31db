/*
 * fuzz_scenario.c: libFuzzer target for the scenario loader. Any byte string must be
 * refused with an error code and a terminated message, or loaded; a loaded scenario's
 * resolved JSON must load again to the very same struct (clients rely on that when the
 * server sends it). Definitions given as paths are resolved against a folder that does not
 * exist, so the fuzzer reads no files.
 */
#include "sim.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const char *const ov[] = {"/physics/dt=0.005"};
    scenario *a = malloc(sizeof *a), *b = malloc(sizeof *b);
    char err[256], *json = NULL;
    if (!a || !b) {
        free(a);
        free(b);
        return 0;
    }
    /* Half the inputs also exercise the override path. */
    int n_ov = size > 0 && (data[0] & 1);
    int rc = scenario_load_string(a, (const char *)data, size, "fuzz.json", "/nonexistent-dir", ov,
                                  n_ov, &json, err, sizeof err);
    if (!memchr(err, '\0', sizeof err))
        abort();
    if (rc == 0) {
        if (!json)
            abort();
        memset(b, 0, sizeof *b);
        if (scenario_load_string(b, json, strlen(json), "resolved", NULL, NULL, 0, NULL, err,
                                 sizeof err) != 0)
            abort();
        if (memcmp(a, b, sizeof *a) != 0)
            abort();
    } else if (json || err[0] == '\0') {
        abort();
    }
    free(json);
    free(a);
    free(b);
    return 0;
}
