/*
 * sv_library.c: the scenario library (--scenarios DIR) and the sessions an admin opens from
 * it. The library is a folder of scenario files (*.json); it is read when an admin lists
 * it or opens a session, so a file added while the server runs is offered at once. A file
 * is named by its name alone: names with a '/' (or "..") are refused before any path is
 * built, so nothing outside the folder can be opened. Runs on the loop's thread; loading a
 * scenario allocates, as opening a session must.
 */
#include "server_local.h"

#include <dirent.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static int is_dir(const char *p)
{
    struct stat st;
    return stat(p, &st) == 0 && S_ISDIR(st.st_mode);
}

void sv_library_init(sv_server *srv)
{
    srv->library[0] = '\0';
    const char *d = srv->cfg.scenario_dir;
    if (d) {
        snprintf(srv->library, sizeof srv->library, "%s", d);
        if (!is_dir(d))
            fprintf(stderr, "crane-server: --scenarios %s: not a directory (the library is empty)\n", d);
        return;
    }
    if (is_dir("scenarios")) {
        snprintf(srv->library, sizeof srv->library, "scenarios");
        return;
    }
#ifdef CRANE_DEFAULT_SCENARIOS
    if (is_dir(CRANE_DEFAULT_SCENARIOS))
        snprintf(srv->library, sizeof srv->library, "%s", CRANE_DEFAULT_SCENARIOS);
#endif
}

static int has_json_suffix(const char *f)
{
    size_t n = strlen(f);
    return n > 5 && strcmp(f + n - 5, ".json") == 0;
}

static int by_file(const void *a, const void *b)
{
    const char *x = a, *y = b;
    return strcmp(x, y);
}

int sv_library_list(const sv_server *srv, msg_scenario_list *out)
{
    memset(out, 0, sizeof *out);
    if (!srv->library[0])
        return 0;
    DIR *d = opendir(srv->library);
    if (!d)
        return SV_EIO;
    char(*names)[PROTO_FILE_LEN + 1] = malloc(PROTO_MAX_SCENARIOS_LISTED * sizeof *names);
    scenario *sc = malloc(sizeof *sc);
    if (!names || !sc) {
        closedir(d);
        free(names);
        free(sc);
        return SV_ENOMEM;
    }
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)) && n < PROTO_MAX_SCENARIOS_LISTED) {
        if (e->d_name[0] == '.' || !has_json_suffix(e->d_name) ||
            strlen(e->d_name) > PROTO_FILE_LEN)
            continue;
        size_t len = strlen(e->d_name); /* at most PROTO_FILE_LEN, checked above */
        memcpy(names[n], e->d_name, len + 1);
        n++;
    }
    closedir(d);
    qsort(names, (size_t)n, sizeof names[0], by_file);
    for (int i = 0; i < n; i++) {
        char path[512], err[256];
        snprintf(path, sizeof path, "%s/%s", srv->library, names[i]);
        /* Only the files that load are offered: a broken one would fail when opened. */
        if (scenario_load_file(sc, path, NULL, 0, NULL, err, sizeof err) != 0) {
            fprintf(stderr, "crane-server: library: %s\n", err);
            continue;
        }
        snprintf(out->e[out->n].file, sizeof out->e[0].file, "%s", names[i]);
        snprintf(out->e[out->n].name, sizeof out->e[0].name, "%s", sc->name);
        out->e[out->n].n_cranes = (uint8_t)sc->n_cranes;
        out->n++;
    }
    free(sc);
    free(names);
    return 0;
}

int sv_library_open(sv_server *srv, const char *file, const char *who, char *err, size_t errlen)
{
    if (!srv->library[0]) {
        snprintf(err, errlen, "the server has no scenario library (--scenarios DIR)");
        return -1;
    }
    if (!file[0] || strchr(file, '/') || strchr(file, '\\') || strcmp(file, "..") == 0 ||
        !has_json_suffix(file) || strlen(file) > PROTO_FILE_LEN) {
        snprintf(err, errlen, "'%.63s' is not a scenario file of the library", file);
        return -1;
    }
    char path[512];
    snprintf(path, sizeof path, "%s/%s", srv->library, file);
    sv_session *s = sv_session_create(0, path, err, errlen);
    if (!s)
        return -1;
    snprintf(s->file, sizeof s->file, "%s", file);
    int si = sv_server_add_session(srv, s, err, errlen);
    if (si < 0) {
        sv_session_destroy(s);
        return -1;
    }
    sv_record_start(srv, s, 0, NULL, 0);
    fprintf(stderr, "session %" PRIu32 ": opened from %s by %s\n", s->id, path, who);
    sv_session_emit(srv, s, PEV_SESSION_OPENED, who, file, v3(0, 0, 0), (double)s->id);
    return si;
}
