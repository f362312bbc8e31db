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

/* Adds n structures scattered over a 2 km square around the site, clear of the crane's own
 * footprint, from a fixed LCG so every run measures the same site. */
static void add_obstacles(scenario *s, int n)
{
    uint32_t seed = 12345;
    for (int i = 0; i < n && s->n_obstacles < SIM_MAX_OBSTACLES; i++) {
        obstacle_def *o = &s->obstacles[s->n_obstacles++];
        memset(o, 0, sizeof *o);
        snprintf(o->id, sizeof o->id, "bench%d", i);
        o->kind = OBST_STRUCTURE;
        double v[3];
        for (int k = 0; k < 3; k++) {
            seed = seed * 1664525u + 1013904223u;
            v[k] = (double)(seed >> 8) / (double)(1u << 24);
        }
        double r = 150 + 850 * v[0], a = 6.283185307179586 * v[1];
        o->center = (vec3){r * cos(a), r * sin(a), 5};
        o->half = (vec3){2 + 4 * v[2], 2 + 3 * v[2], 5};
        o->yaw = a;
    }
}

/* The demo's default scenario, which the broadphase and turbulence lines measure against its
 * own step time (a substring "s0-" also matched s0-tower-erection, whose time was then
 * divided by s0-tower-lift's). */
static int is_default(const char *path)
{
    const char *base = strrchr(path, '/');
    return strcmp(base ? base + 1 : path, "s0-tower-lift.json") == 0;
}

/* Runs one scenario; returns microseconds per step. */
static double bench_one(const char *path, int extra_obstacles, double turbulence_mps)
{
    static scenario s;
    char err[512];
    if (scenario_load_file(&s, path, NULL, 0, NULL, err, sizeof err) != 0) {
        printf("%-28s load failed: %s\n", strrchr(path, '/') + 1, err);
        return 0;
    }
    add_obstacles(&s, extra_obstacles);
    s.wind.turb_sigma_mps = turbulence_mps; /* Kaimal turbulence (48 sines per force call) */
    s.wind.turb_seed = 1;
    world *w = world_create(&s);
    if (!w)
        return 0;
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
    /* The final state's hash: two builds that claim the same physics print the same. */
    printf("%-28s cranes %d  bodies %d  ropes %2d  obstacles %4d  dt %.5f s  %7.2f us/step  "
           "%9.0fx real time  (%.2fx the 2000x target)  hash %016llx\n",
           strrchr(path, '/') + 1, s.n_cranes, s.n_bodies, s.n_ropes, s.n_obstacles, s.dt, us,
           speed, speed / 2000.0, (unsigned long long)world_hash(w));
    world_destroy(w);
    return us;
}

/* bench_step [DIR [NAME]]: every scenario of DIR (default scenarios) and the broadphase and
 * turbulence lines, or only the scenarios whose file name contains NAME (for a profiler's
 * run of one: 60 simulated seconds each, nothing else). */
int main(int argc, char **argv)
{
    const char *dir = argc > 1 ? argv[1] : "scenarios";
    const char *only = argc > 2 ? argv[2] : NULL;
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
        if (l > 5 && strcmp(e->d_name + l - 5, ".json") == 0 &&
            (!only || strstr(e->d_name, only))) {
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
    double base = 0;
    for (int i = 0; i < n; i++) {
        double us = bench_one(names[i], 0, 0);
        if (is_default(names[i]))
            base = us;
    }
    /* The broadphase: the default scenario again with 1,000 more structures on the site; in
     * the full run only, so that a profiler's run of one scenario measures that one alone. */
    for (int i = 0; i < n && !only; i++)
        if (is_default(names[i]) && base > 0) {
            double us = bench_one(names[i], 1000, 0);
            printf("broadphase: 1,000 extra obstacles cost %.2fx the step time of the same "
                   "scenario without them\n",
                   us / base);
            us = bench_one(names[i], 0, 1.5);
            printf("turbulence: Kaimal turbulence of 1.5 m/s costs %.2fx the step time of the "
                   "same scenario without it\n",
                   us / base);
        }
    for (int i = 0; i < n; i++)
        free(names[i]);
    return 0;
}
