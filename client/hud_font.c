/*
 * hud_font.c: bakes a TrueType font (DejaVu Sans by default) into one alpha atlas at three
 * pixel sizes with stb_truetype. The only file that includes stb_truetype.h; its warnings
 * are relaxed for that include alone. Setup only: the frame loop reads the baked glyphs.
 */
#include "gfx_local.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wsign-conversion"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-prototypes"
#pragma GCC diagnostic ignored "-Wstrict-prototypes"
#pragma GCC diagnostic ignored "-Wcast-qual"
#pragma GCC diagnostic ignored "-Wpedantic"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wimplicit-fallthrough"
#define STB_TRUETYPE_IMPLEMENTATION
#define STBTT_STATIC
#include <stb/stb_truetype.h>
#pragma GCC diagnostic pop

#define DEFAULT_FONT "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"

int hud_font_load(hud_font *f, const char *path, char *err, size_t errlen)
{
    memset(f, 0, sizeof *f);
    f->px[0] = 15;
    f->px[1] = 22;
    f->px[2] = 56;
    f->atlas = calloc(HUD_ATLAS_W, HUD_ATLAS_H);
    if (!f->atlas) {
        snprintf(err, errlen, "out of memory");
        return -1;
    }
    /* an opaque white corner for solid rectangles, whether or not the font loads */
    for (int y = 0; y < 4; y++)
        for (int x = 0; x < 4; x++)
            f->atlas[y * HUD_ATLAS_W + x] = 255;
    if (!path)
        path = DEFAULT_FONT;
    FILE *fp = fopen(path, "rb");
    if (!fp) {
        snprintf(err, errlen, "%s: cannot open the font (install fonts-dejavu-core)", path);
        return -1;
    }
    unsigned char *ttf = NULL;
    long n = 0;
    if (fseek(fp, 0, SEEK_END) == 0 && (n = ftell(fp)) > 0 && fseek(fp, 0, SEEK_SET) == 0)
        ttf = malloc((size_t)n);
    if (!ttf || fread(ttf, 1, (size_t)n, fp) != (size_t)n) {
        fclose(fp);
        free(ttf);
        snprintf(err, errlen, "%s: cannot read the font", path);
        return -1;
    }
    fclose(fp);
    /* three bands of the atlas, one per size */
    static const int band_y[HUD_FONT_SIZES] = {4, 64, 160};
    static const int band_h[HUD_FONT_SIZES] = {60, 96, HUD_ATLAS_H - 160};
    int ok = 1;
    for (int s = 0; s < HUD_FONT_SIZES; s++) {
        stbtt_bakedchar bc[96];
        int r = stbtt_BakeFontBitmap(ttf, 0, f->px[s], f->atlas + band_y[s] * HUD_ATLAS_W,
                                     HUD_ATLAS_W, band_h[s], 32, 96, bc);
        if (r == 0)
            ok = 0;
        for (int i = 0; i < 96; i++) {
            f->g[s][i].x0 = bc[i].x0;
            f->g[s][i].y0 = (float)(bc[i].y0 + band_y[s]);
            f->g[s][i].x1 = bc[i].x1;
            f->g[s][i].y1 = (float)(bc[i].y1 + band_y[s]);
            f->g[s][i].xoff = bc[i].xoff;
            f->g[s][i].yoff = bc[i].yoff;
            f->g[s][i].xadvance = bc[i].xadvance;
        }
    }
    /* baking clears the band; restore the white corner */
    for (int y = 0; y < 4; y++)
        for (int x = 0; x < 4; x++)
            f->atlas[y * HUD_ATLAS_W + x] = 255;
    free(ttf);
    f->ok = ok;
    if (!ok)
        snprintf(err, errlen, "%s: glyphs do not fit the atlas", path);
    return ok ? 0 : -1;
}

void hud_font_free(hud_font *f)
{
    if (!f)
        return;
    free(f->atlas);
    f->atlas = NULL;
    f->ok = 0;
}
