/*
 * bench_step: microseconds per world_step() and speed as a multiple of real time, per
 * scenario, with every lever of every crane moving (a busy operator), measured on CPU time.
 * The baseline in the same run is real time itself (1x) and the target (2000x for
 * a single crane on one core).
 */
#define _POSIX_C_SOURCE 200809L
#include "sim.h"

#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double cpu_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static void bench_one(const char *path)
{
    static scenario s;
    char err[512];
    if (scenario_load_file(&s, path, NULL, 0, NULL, err, sizeof err) != 0) {
        printf("%-28s load failed: %s\n", strrchr(path, '/') + 1, err);
        return;
    }
    world *w = world_create(&s);
    if (!w)
        return;
    world_inputs in;
    memset(&in, 0, sizeof in);
    const double sim_s = 60.0;
    long steps = 0;
    double t0 = cpu_seconds();
    while (world_get_state(w)->t < sim_s) {
        double t = world_get_state(w)->t;
        /* Gentle, continuous motion of every axis so the bench is not an idle world. */
        for (int c = 0; c < s.n_cranes; c++)
            for (int a = 0; a < s.cranes[c].n_axes; a++)
                in.crane[c].lever[a] = 0.4 * sin(0.05 * t + a);
        world_step(w, &in, s.dt);
        steps++;
    }
    double cpu = cpu_seconds() - t0;
    double us = 1e6 * cpu / (double)steps;
    double speed = sim_s / cpu;
    printf("%-28s cranes %d  bodies %d  ropes %2d  obstacles %4d  dt %.5f s  %7.2f us/step  "
           "%9.0fx real time  (%.2fx the 2000x target)\n",
           strrchr(path, '/') + 1, s.n_cranes, s.n_bodies, s.n_ropes, s.n_obstacles, s.dt, us,
           speed, speed / 2000.0);
    world_destroy(w);
}

int main(int argc, char **argv)
{
    const char *dir = argc > 1 ? argv[1] : "scenarios";
    DIR *d = opendir(dir);
    if (!d) {
        fprintf(stderr, "bench_step: cannot open %s\n", dir);
        return 2;
    }
    char *names[256];
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)) && n < 256) {
        size_t l = strlen(e->d_name);
        if (l > 5 && strcmp(e->d_name + l - 5, ".json") == 0) {
            size_t need = strlen(dir) + l + 2;
            names[n] = malloc(need);
            snprintf(names[n], need, "%s/%s", dir, e->d_name);
            n++;
        }
    }
    closedir(d);
    qsort(names, (size_t)n, sizeof names[0], cmp_str);
    printf(
        "world_step benchmark: 60 simulated seconds per scenario, all levers moving, CPU time\n");
    for (int i = 0; i < n; i++) {
        bench_one(names[i]);
        free(names[i]);
    }
    return 0;
}
