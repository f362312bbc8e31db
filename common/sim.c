/*
 * sim.c: what belongs to the module as a whole rather than to one of its objects: the text
 * of the SIM_E* codes, reading a whole file into memory (scenarios, crane definitions
 * and input scripts are all read this way, and so are recordings by record/), and the
 * wording of a refused command-line option, which crane-sim and crane-client share.
 */
#include "sim.h"

#include <errno.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>

const char *sim_strerror(int err)
{
    switch (err) {
#define SIM_ERR_CASE(name, val, text)                                                              \
    case val:                                                                                      \
        return text;
        SIM_ERRORS(SIM_ERR_CASE)
#undef SIM_ERR_CASE
    }
    return "unknown error";
}

char *sim_read_file(const char *path, size_t max, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    size_t cap = 4096, n = 0;
    char *buf = malloc(cap);
    int err = buf ? 0 : ENOMEM;
    while (!err) {
        n += fread(buf + n, 1, cap - n - 1, f);
        if (ferror(f))
            err = errno ? errno : EIO;
        else if (n > max)
            err = EFBIG;
        else if (feof(f))
            break;
        else if (n + 1 == cap) {
            char *grown = realloc(buf, cap * 2);
            if (grown) {
                buf = grown;
                cap *= 2;
            } else {
                err = ENOMEM;
            }
        }
    }
    fclose(f);
    if (err) {
        free(buf);
        errno = err;
        return NULL;
    }
    buf[n] = '\0';
    *len = n;
    return buf;
}

void sim_option_error(char *buf, size_t cap, const char *prog, const struct option *opts, int c,
                      int opt, const char *word)
{
    const char *name = NULL;
    for (const struct option *lo = opts; lo->name; lo++)
        if (opt && lo->val == opt)
            name = lo->name;
    /* No prefix for a caller that adds its own (crane-server's main() prefixes every
     * refusal of its command line). */
    const char *sep = prog ? ": " : "";
    if (!prog)
        prog = "";
    if (c == ':')
        snprintf(buf, cap, "%s%s--%s needs a value (see --help)", prog, sep, name ? name : "?");
    else if (name)
        snprintf(buf, cap, "%s%s--%s takes no value (see --help)", prog, sep, name);
    else if (opt)
        snprintf(buf, cap, "%s%sunknown option '-%c' (see --help)", prog, sep, opt);
    else
        snprintf(buf, cap, "%s%sunknown option '%s' (see --help)", prog, sep, word);
}
