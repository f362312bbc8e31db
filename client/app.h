/*
 * app.h: the crane-client program (not the client core): its options and its modes. main.c
 * parses the command line; headless.c runs the bot. The windowed mode will be a third file
 * with its own *_run() taking the same options.
 */
#ifndef CRANE_CLIENT_APP_H
#define CRANE_CLIENT_APP_H

#include <stdint.h>

/* Exit statuses of crane-client (docs/client.md). */
enum {
    APP_EXIT_OK = 0,       /* the task completed, the duration or the script ended */
    APP_EXIT_RUNTIME = 1,  /* local failure: a write failed, the server's scenario broke a script */
    APP_EXIT_USAGE = 2,    /* bad command line, unreadable script, windowed mode not built */
    APP_EXIT_REJECTED = 3, /* the server refused the join (the reason is printed) */
    APP_EXIT_TIMEOUT = 4,  /* no answer for 5 s or no welcome in 30 s; no snapshot for 5 s */
    APP_EXIT_CLOSED = 5,   /* the server closed the connection after the join */
};

typedef struct {
    int headless;
    const char *host; /* owned by argv */
    uint16_t port;
    const char *code;
    const char *name;
    const char *script_path;
    const char *events_path; /* "-" = stdout */
    const char *csv_path;    /* "-" = stdout */
    double duration_s;       /* 0: no limit */
    double rate_hz;          /* CSV rows per second of local time */
    double linger_s;         /* keep running this long after `complete` */
    double delay_s;          /* minimum interpolation delay; 0: the core's default */
    double time_scale;       /* --time-scale: session time per wall second; 0: 1 */
    int quiet;
    /* windowed mode (win_app.c) */
    const char *camera; /* initial camera name, NULL: the role's default */
    int fullscreen;
    int msaa; /* --msaa: 0 not given (4 on hardware, off on software GL), -1 off, N samples */
    const char *screenshot_path; /* write a PNG after after_s seconds of session, then exit */
    double after_s;
    int width, height;        /* window size, 0: 1280 x 720 */
    const char *gamepad_path; /* gamepad mapping (data/input/gamepad.json) */
    int mute;                 /* --mute: no sound device at all */
    char host_buf[256];
} app_options;

/* Runs the headless bot until it is done; returns an APP_EXIT_* status. Messages go to
 * stderr, prefixed "crane-client: ". */
int headless_run(const app_options *o);
/* Runs the windowed client (win_app.c) until the window closes; returns an APP_EXIT_*
 * status. Exists when crane-client was built with GLFW and libepoxy (CRANE_HAVE_GFX). */
int windowed_run(const app_options *o);

#endif
