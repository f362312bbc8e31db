/*
 * gfx_png.c: screenshots as PNG files, and reading any PNG back (the render tests check
 * pixels of screenshots, and of reference images in any PNG flavour). The work is stb's
 * (stb_image_write and stb_image, from Debian's libstb, which builds their implementations
 * into libstb.so): this file only turns a glReadPixels buffer, rows from the bottom, into
 * top-first rows and back. The only file that includes stb_image*.h.
 */
#include "gfx_local.h"

#include <stb/stb_image.h>
#include <stb/stb_image_write.h>
#include <stdlib.h>
#include <string.h>

int gfx_png_write(const char *path, const uint8_t *rgb, int w, int h, int bottom_up)
{
    if (!path || !rgb || w <= 0 || h <= 0 || w > 16384 || h > 16384)
        return -1;
    size_t row = (size_t)w * 3;
    const uint8_t *top_first = rgb;
    uint8_t *flipped = NULL;
    if (bottom_up) {
        /* stb can flip on write, but through a global switch; a copy keeps it local. */
        flipped = malloc(row * (size_t)h);
        if (!flipped)
            return -1;
        for (int y = 0; y < h; y++)
            memcpy(flipped + row * (size_t)y, rgb + row * (size_t)(h - 1 - y), row);
        top_first = flipped;
    }
    int ok = stbi_write_png(path, w, h, 3, top_first, (int)row);
    free(flipped);
    return ok ? 0 : -1;
}

int gfx_png_read(const char *path, uint8_t **rgb, int *w, int *h)
{
    int n = 0;
    uint8_t *p = path ? stbi_load(path, w, h, &n, 3) : NULL;
    if (!p)
        return -1;
    /* stb allocates with malloc (STBI_MALLOC's default): the caller's free() releases it. */
    *rgb = p;
    return 0;
}
