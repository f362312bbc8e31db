/*
 * win_glfw.c: the window, and the only file that calls GLFW. It opens a GL 3.3 core
 * context (depth and stencil, no multisampled visual: see win_create), and turns GLFW's
 * callbacks and polls into a win_input: keys held, keys pressed since the last poll (in
 * order), mouse motion and scroll, and the first gamepad through GLFW's gamepad mapping.
 * WK_* codes are GLFW's.
 */
#include "gfx_local.h"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

_Static_assert(WK_A == GLFW_KEY_A && WK_F1 == GLFW_KEY_F1 && WK_ESCAPE == GLFW_KEY_ESCAPE &&
                   WK_LSHIFT == GLFW_KEY_LEFT_SHIFT && WK_UP == GLFW_KEY_UP &&
                   WK_PAGE_UP == GLFW_KEY_PAGE_UP && WK__COUNT > GLFW_KEY_LAST,
               "WK_* codes must be GLFW's");

struct win_window {
    GLFWwindow *w;
    /* accumulated between polls by the callbacks */
    int pressed[WIN_MAX_PRESSES];
    int n_pressed;
    double scroll;
    uint8_t pad_prev[15];
};

static char glfw_err[256];

static void on_error(int code, const char *msg)
{
    snprintf(glfw_err, sizeof glfw_err, "GLFW error %d: %s", code, msg);
}

static void on_key(GLFWwindow *gw, int key, int scancode, int action, int mods)
{
    (void)scancode;
    (void)mods;
    win_window *w = glfwGetWindowUserPointer(gw);
    if (action == GLFW_PRESS && key >= 0 && key < WK__COUNT && w->n_pressed < WIN_MAX_PRESSES)
        w->pressed[w->n_pressed++] = key;
}

static void on_scroll(GLFWwindow *gw, double dx, double dy)
{
    (void)dx;
    win_window *w = glfwGetWindowUserPointer(gw);
    w->scroll += dy;
}

int win_init(char *err, size_t errlen)
{
    glfwSetErrorCallback(on_error);
    if (!glfwInit()) {
        snprintf(err, errlen, "cannot initialise GLFW (no display?) %s", glfw_err);
        return -1;
    }
    return 0;
}

void win_terminate(void)
{
    glfwTerminate();
}

win_window *win_create(const win_config *cfg, char *err, size_t errlen)
{
    if (win_init(err, errlen) != 0)
        return NULL;
    win_window *w = calloc(1, sizeof *w);
    if (!w) {
        glfwTerminate();
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    int width = cfg->width > 0 ? cfg->width : 1280, height = cfg->height > 0 ? cfg->height : 720;
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
    /* No multisampled visual: under llvmpipe choosing one doubles the window's creation time
     * (0.45 s against 0.22 s) and resolving it costs 10 ms a frame; the renderer multisamples
     * into its own framebuffer when that pays (gfx_renderer_create). */
    glfwWindowHint(GLFW_SAMPLES, 0);
    glfwWindowHint(GLFW_DEPTH_BITS, 24);
    glfwWindowHint(GLFW_STENCIL_BITS, 8); /* the shadows' stencil */
    GLFWmonitor *mon = NULL;
    if (cfg->fullscreen) {
        mon = glfwGetPrimaryMonitor();
        const GLFWvidmode *mode = mon ? glfwGetVideoMode(mon) : NULL;
        if (mode) {
            width = mode->width;
            height = mode->height;
        }
    }
    w->w = glfwCreateWindow(width, height, cfg->title ? cfg->title : "crane-client", mon, NULL);
    if (!w->w) {
        snprintf(err, errlen, "cannot open a GL 3.3 core window: %s", glfw_err);
        free(w);
        glfwTerminate();
        return NULL;
    }
    glfwMakeContextCurrent(w->w);
    glfwSwapInterval(cfg->vsync ? 1 : 0);
    glfwSetWindowUserPointer(w->w, w);
    glfwSetKeyCallback(w->w, on_key);
    glfwSetScrollCallback(w->w, on_scroll);
    return w;
}

void win_destroy(win_window *w)
{
    if (!w)
        return;
    glfwDestroyWindow(w->w);
    free(w);
    glfwTerminate();
}

void win_poll(win_window *w, win_input *in)
{
    double ox = in->mouse_x, oy = in->mouse_y;
    w->n_pressed = 0;
    w->scroll = 0;
    glfwPollEvents();
    for (int k = 32; k < WK__COUNT; k++) {
        int s = glfwGetKey(w->w, k);
        in->down[k] = s == GLFW_PRESS;
    }
    memcpy(in->pressed, w->pressed, sizeof(int) * (size_t)w->n_pressed);
    in->n_pressed = w->n_pressed;
    in->shift = in->down[WK_LSHIFT] || in->down[WK_RSHIFT];
    in->ctrl = in->down[WK_LCTRL] || in->down[WK_RCTRL];
    glfwGetCursorPos(w->w, &in->mouse_x, &in->mouse_y);
    in->mouse_dx = in->mouse_x - ox;
    in->mouse_dy = in->mouse_y - oy;
    in->scroll = w->scroll;
    in->mouse_left = glfwGetMouseButton(w->w, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
    in->mouse_right = glfwGetMouseButton(w->w, GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS;
    in->mouse_middle = glfwGetMouseButton(w->w, GLFW_MOUSE_BUTTON_MIDDLE) == GLFW_PRESS;
    GLFWgamepadstate gp;
    in->gamepad = 0;
    memset(in->pad_pressed, 0, sizeof in->pad_pressed);
    for (int j = GLFW_JOYSTICK_1; j <= GLFW_JOYSTICK_LAST; j++) {
        if (glfwJoystickIsGamepad(j) && glfwGetGamepadState(j, &gp)) {
            in->gamepad = 1;
            for (int a = 0; a < 6; a++)
                in->pad_axes[a] = gp.axes[a];
            for (int b = 0; b < 15; b++) {
                in->pad_buttons[b] = gp.buttons[b];
                in->pad_pressed[b] = gp.buttons[b] && !w->pad_prev[b];
                w->pad_prev[b] = gp.buttons[b];
            }
            break;
        }
    }
}

int win_should_close(const win_window *w)
{
    return glfwWindowShouldClose(w->w);
}
void win_request_close(win_window *w)
{
    glfwSetWindowShouldClose(w->w, GLFW_TRUE);
}
void win_swap(win_window *w)
{
    glfwSwapBuffers(w->w);
}

void win_size(const win_window *w, int *win_w, int *win_h, int *fb_w, int *fb_h)
{
    glfwGetWindowSize(w->w, win_w, win_h);
    glfwGetFramebufferSize(w->w, fb_w, fb_h);
}

void win_capture_mouse(win_window *w, int on)
{
    glfwSetInputMode(w->w, GLFW_CURSOR, on ? GLFW_CURSOR_DISABLED : GLFW_CURSOR_NORMAL);
}
