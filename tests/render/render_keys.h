/*
 * render_keys.h: what the render tests that press keys share (test_render_lobby.c,
 * test_render_deductions.c): real key presses into a crane-client window under the test's
 * Xvfb (xdotool, scripts/deps.sh), a client started in a folder of the test's (its F12
 * pictures, crane-shot-N.png, go there) and those pictures taken and read, and the
 * screenshot's lines of text found by colour. Include after <cmocka.h> and harness.h.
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
 * windows named crane-client found the first one whatever the pid. --onlyvisible: the
 * window is mapped before it is given the focus (focusing one that is not yet viewable
 * fails); the search and the focus are tried up to five times, half a second apart, before
 * the keys go. */
static inline void rk_press(pid_t pid, const char *keys)
{
    char cmd[768];
    snprintf(cmd, sizeof cmd,
             "ok=0; for i in 1 2 3 4 5; do "
             "w=$(xdotool search --all --onlyvisible --sync --pid %ld --name '^crane-client$' "
             "| head -1) && xdotool windowfocus --sync \"$w\" && { ok=1; break; }; sleep 0.5; "
             "done; [ $ok = 1 ] && xdotool key --delay 150 %s",
             (long)pid, keys);
    assert_int_equal(system(cmd), 0);
}

typedef struct {
    uint8_t *rgb;
    int w, h;
} rk_image;

/* Starts argv (argv[0] a path, at most 30 words, NULL-terminated) with dir as its working
 * folder and stderr to err_path, as it_spawn does; returns the pid (the client's own: sh
 * execs it). */
static inline pid_t rk_spawn_in(it_procs *ps, const char *dir, const char *const *argv,
                                const char *err_path)
{
    const char *sh[36] = {"/bin/sh", "-c", "cd \"$0\" && exec \"$@\"", dir};
    int n = 4;
    for (int i = 0; argv[i] && n < 35; i++)
        sh[n++] = argv[i];
    sh[n] = NULL;
    return it_spawn(ps, sh, NULL, err_path);
}

/* Presses F12 in the window of pid, started in dir with its stderr in err_path, waits for
 * its n-th picture (crane-shot-N.png) and reads it into img (free img->rgb). */
static inline void rk_shoot(pid_t pid, const char *dir, const char *err_path, int n, rk_image *img)
{
    char want[64], png[512];
    snprintf(want, sizeof want, "wrote crane-shot-%d.png", n);
    rk_press(pid, "F12");
    it_assert_file_wait_for(err_path, want, 60.0);
    snprintf(png, sizeof png, "%s/crane-shot-%d.png", dir, n);
    img->rgb = NULL;
    assert_int_equal(gfx_png_read(png, &img->rgb, &img->w, &img->h), 0);
}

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
