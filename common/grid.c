/*
 * grid.c: the broadphase of the obstacles (those on a moving deck by the box they sweep). A uniform
 * grid over the site (8 m cells, grown until it has at most 65,536 of them) lists in each cell the
 * obstacles whose bounding box covers it (CSR: start[], items[]), so a moving part asks only the
 * cells its own box covers and a thousand obstacles cost a few look-ups. Built once by
 * world_create(); the contact model (dynamics.c) and the collision pairs (collision.c)
 * query it.
 */
#include "sim_local.h"

#include <stdlib.h>

/* An obstacle on the moving deck is listed wherever the deck can take it. */
static void obstacle_aabb(const scenario *sc, const obstacle_def *o, vec3 *lo, vec3 *hi)
{
    double c = fabs(cos(o->yaw)), s = fabs(sin(o->yaw));
    vec3 reach = sim_kin_deck_reach(sc, o);
    double ex = c * o->half.x + s * o->half.y + reach.x;
    double ey = s * o->half.x + c * o->half.y + reach.y, ez = o->half.z + reach.z;
    *lo = v3(o->center.x - ex, o->center.y - ey, o->center.z - ez);
    *hi = v3(o->center.x + ex, o->center.y + ey, o->center.z + ez);
}

int sim_grid_build(sim_grid *g, const scenario *s)
{
    memset(g, 0, sizeof *g);
    int n = s->n_obstacles;
    g->cell = 8.0;
    g->n_obst = n;
    if (n == 0)
        return 0;
    vec3 lo = v3(INFINITY, INFINITY, 0), hi = v3(-INFINITY, -INFINITY, 0);
    for (int i = 0; i < n; i++) {
        vec3 a, b;
        obstacle_aabb(s, &s->obstacles[i], &a, &b);
        lo.x = fmin(lo.x, a.x);
        lo.y = fmin(lo.y, a.y);
        hi.x = fmax(hi.x, b.x);
        hi.y = fmax(hi.y, b.y);
    }
    g->x0 = lo.x;
    g->y0 = lo.y;
    g->nx = (int)((hi.x - lo.x) / g->cell) + 1;
    g->ny = (int)((hi.y - lo.y) / g->cell) + 1;
    /* Keep the grid bounded however large the site: grow the cell instead. */
    while ((long)g->nx * g->ny > 65536) {
        g->cell *= 2;
        g->nx = (int)((hi.x - lo.x) / g->cell) + 1;
        g->ny = (int)((hi.y - lo.y) / g->cell) + 1;
    }
    int cells = g->nx * g->ny;
    g->start = calloc((size_t)cells + 1, sizeof(int));
    g->stamp = calloc((size_t)n, sizeof(unsigned));
    g->cs = malloc(sizeof(double) * 2 * (size_t)n);
    g->lo = malloc(sizeof(vec3) * (size_t)n);
    g->hi = malloc(sizeof(vec3) * (size_t)n);
    if (!g->start || !g->stamp || !g->cs || !g->lo || !g->hi)
        goto fail;
    for (int i = 0; i < n; i++) {
        g->cs[2 * i] = cos(s->obstacles[i].yaw);
        g->cs[2 * i + 1] = sin(s->obstacles[i].yaw);
        obstacle_aabb(s, &s->obstacles[i], &g->lo[i], &g->hi[i]);
    }
    /* Two passes: count, then fill. */
    for (int pass = 0; pass < 2; pass++) {
        int *cursor = NULL;
        if (pass == 1) {
            for (int c = 0; c < cells; c++)
                g->start[c + 1] += g->start[c];
            g->n_items = g->start[cells];
            g->items = malloc(sizeof(int) * (size_t)(g->n_items > 0 ? g->n_items : 1));
            cursor = calloc((size_t)cells, sizeof(int));
            if (!g->items || !cursor) {
                free(cursor);
                goto fail;
            }
        }
        for (int i = 0; i < n; i++) {
            vec3 a, b;
            obstacle_aabb(s, &s->obstacles[i], &a, &b);
            int x0 = (int)((a.x - g->x0) / g->cell), x1 = (int)((b.x - g->x0) / g->cell);
            int y0 = (int)((a.y - g->y0) / g->cell), y1 = (int)((b.y - g->y0) / g->cell);
            for (int y = y0; y <= y1 && y < g->ny; y++)
                for (int x = x0; x <= x1 && x < g->nx; x++) {
                    int c = y * g->nx + x;
                    if (pass == 0)
                        g->start[c + 1]++;
                    else
                        g->items[g->start[c] + cursor[c]++] = i;
                }
        }
        free(cursor);
    }
    return 0;
fail:
    sim_grid_free(g);
    return SIM_ENOMEM;
}

void sim_grid_free(sim_grid *g)
{
    free(g->start);
    free(g->items);
    free(g->stamp);
    free(g->cs);
    free(g->lo);
    free(g->hi);
    memset(g, 0, sizeof *g);
}

void sim_grid_query(sim_grid *g, vec3 lo, vec3 hi, void (*fn)(int, void *), void *ctx)
{
    if (!g->start)
        return;
    if (g->n_obst <= 16) {
        /* A handful of obstacles: a straight scan of their boxes is cheaper than cells. */
        for (int i = 0; i < g->n_obst; i++)
            if (!(g->lo[i].x > hi.x || g->hi[i].x < lo.x || g->lo[i].y > hi.y ||
                  g->hi[i].y < lo.y || g->lo[i].z > hi.z || g->hi[i].z < lo.z))
                fn(i, ctx);
        return;
    }
    double fx0 = floor((lo.x - g->x0) / g->cell), fx1 = floor((hi.x - g->x0) / g->cell);
    double fy0 = floor((lo.y - g->y0) / g->cell), fy1 = floor((hi.y - g->y0) / g->cell);
    if (!(fx1 >= 0 && fy1 >= 0 && fx0 < g->nx && fy0 < g->ny))
        return;
    int x0 = fx0 < 0 ? 0 : (int)fx0, y0 = fy0 < 0 ? 0 : (int)fy0;
    int x1 = fx1 >= g->nx ? g->nx - 1 : (int)fx1, y1 = fy1 >= g->ny ? g->ny - 1 : (int)fy1;
    if (++g->stamp_now == 0) {
        memset(g->stamp, 0, sizeof(unsigned) * (size_t)g->n_obst);
        g->stamp_now = 1;
    }
    for (int y = y0; y <= y1; y++)
        for (int x = x0; x <= x1; x++) {
            int c = y * g->nx + x;
            for (int k = g->start[c]; k < g->start[c + 1]; k++) {
                int i = g->items[k];
                if (g->stamp[i] == g->stamp_now)
                    continue;
                g->stamp[i] = g->stamp_now;
                if (g->lo[i].x > hi.x || g->hi[i].x < lo.x || g->lo[i].y > hi.y ||
                    g->hi[i].y < lo.y || g->lo[i].z > hi.z || g->hi[i].z < lo.z)
                    continue;
                fn(i, ctx);
            }
        }
}
