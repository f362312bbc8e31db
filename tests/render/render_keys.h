/*
 * render_keys.h: what the render tests that press keys share (test_render_lobby.c,
 * test_render_deductions.c): real key presses into a crane-client window under the test's
 * Xvfb (xdotool, scripts/deps.sh), and the screenshot's lines of text found by colour.
 * Include after <cmocka.h>.
 */
#ifndef CRANE_RENDER_KEYS_H
#define CRANE_RENDER_KEYS_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/types.h>

/* 1 when xdotool can run (the tests skip with a message otherwise). */
static inline int rk_have_xdotool(void)
{
    return system("xdotool version >/dev/null 2>&1") == 0;
}

/* Presses keys (xdotool key names) in the window of the client pid, one every 150 ms.
 * --all: xdotool's search matches any one of its conditions unless told, which with two
 * windows named crane-client found the first one whatever the pid. */
static inline void rk_press(pid_t pid, const char *keys)
{
    char cmd[512];
    snprintf(cmd, sizeof cmd,
             "w=$(xdotool search --all --sync --pid %ld --name '^crane-client$' | head -1) && "
             "xdotool windowfocus --sync \"$w\" && xdotool key --delay 150 %s",
             (long)pid, keys);
    assert_int_equal(system(cmd), 0);
}

typedef struct {
    uint8_t *rgb;
    int w, h;
} rk_image;

static inline const uint8_t *rk_px(const rk_image *s, int x, int y)
{
    return s->rgb + ((size_t)y * (size_t)s->w + (size_t)x) * 3;
}

/* The rows y0..y1 with at least min pixels of a colour in columns x0..x1, grouped into
 * lines (rows less than 4 apart are one line); the lines' first rows go to first[]. */
static inline int rk_lines(const rk_image *s, int x0, int x1, int y0, int y1, int min,
                           int (*band)(const uint8_t *), int *first, int max)
{
    int n = 0, last = -100;
    for (int y = y0; y <= y1 && y < s->h; y++) {
        int k = 0;
        for (int x = x0; x <= x1 && x < s->w; x++)
            k += band(rk_px(s, x, y));
        if (k < min)
            continue;
        if (y - last >= 4 && n < max)
            first[n++] = y;
        last = y;
    }
    return n;
}

#endif
