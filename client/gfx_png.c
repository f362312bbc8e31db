/*
 * gfx_png.c: writes screenshots as PNG without a compression library: 8-bit RGB, one IDAT
 * chunk holding a zlib stream of stored (uncompressed) deflate blocks, with our own CRC-32
 * (PNG chunks) and Adler-32 (zlib). The reader accepts exactly what the writer produces, so
 * the render tests can check pixels without a PNG dependency either.
 */
#include "gfx_local.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static uint32_t crc_table[256];
static int crc_ready;

static void crc_init(void)
{
    for (uint32_t n = 0; n < 256; n++) {
        uint32_t c = n;
        for (int k = 0; k < 8; k++)
            c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
        crc_table[n] = c;
    }
    crc_ready = 1;
}

static uint32_t crc_update(uint32_t crc, const uint8_t *p, size_t n)
{
    for (size_t i = 0; i < n; i++)
        crc = crc_table[(crc ^ p[i]) & 0xff] ^ (crc >> 8);
    return crc;
}

typedef struct {
    FILE *f;
    uint32_t crc;
    uint32_t a, b; /* Adler-32 halves */
    int err;
} png_out;

static void out_bytes(png_out *o, const uint8_t *p, size_t n)
{
    if (fwrite(p, 1, n, o->f) != n)
        o->err = 1;
    o->crc = crc_update(o->crc, p, n);
}

static void put32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v >> 24);
    p[1] = (uint8_t)(v >> 16);
    p[2] = (uint8_t)(v >> 8);
    p[3] = (uint8_t)v;
}

static uint32_t get32(const uint8_t *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

static void chunk_begin(png_out *o, const char *type, uint32_t len)
{
    uint8_t h[4];
    put32(h, len);
    if (fwrite(h, 1, 4, o->f) != 4)
        o->err = 1;
    o->crc = 0xffffffffu;
    out_bytes(o, (const uint8_t *)type, 4);
}

static void chunk_end(png_out *o)
{
    uint8_t h[4];
    put32(h, o->crc ^ 0xffffffffu);
    if (fwrite(h, 1, 4, o->f) != 4)
        o->err = 1;
}

/* Raw (filtered) image bytes go through here: deflate stored blocks of <= 65535 bytes. */
typedef struct {
    png_out *o;
    size_t block_left, total_left;
} stored_stream;

static void stored_bytes(stored_stream *s, const uint8_t *p, size_t n)
{
    while (n > 0) {
        if (s->block_left == 0) {
            size_t len = s->total_left < 65535 ? s->total_left : 65535;
            uint8_t h[5];
            h[0] = s->total_left == len ? 1 : 0; /* BFINAL, BTYPE 00 */
            h[1] = (uint8_t)len;
            h[2] = (uint8_t)(len >> 8);
            h[3] = (uint8_t)~len;
            h[4] = (uint8_t)(~len >> 8);
            out_bytes(s->o, h, 5);
            s->block_left = len;
        }
        size_t k = n < s->block_left ? n : s->block_left;
        out_bytes(s->o, p, k);
        for (size_t i = 0; i < k; i++) {
            s->o->a = (s->o->a + p[i]) % 65521u;
            s->o->b = (s->o->b + s->o->a) % 65521u;
        }
        p += k;
        n -= k;
        s->block_left -= k;
        s->total_left -= k;
    }
}

int gfx_png_write(const char *path, const uint8_t *rgb, int w, int h, int bottom_up)
{
    if (!crc_ready)
        crc_init();
    if (w <= 0 || h <= 0)
        return -1;
    FILE *f = fopen(path, "wb");
    if (!f)
        return -1;
    png_out o = {.f = f, .a = 1, .b = 0};
    static const uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (fwrite(sig, 1, 8, f) != 8)
        o.err = 1;
    uint8_t ihdr[13];
    put32(ihdr, (uint32_t)w);
    put32(ihdr + 4, (uint32_t)h);
    ihdr[8] = 8;  /* bit depth */
    ihdr[9] = 2;  /* RGB */
    ihdr[10] = 0; /* deflate */
    ihdr[11] = 0; /* filter method */
    ihdr[12] = 0; /* no interlace */
    chunk_begin(&o, "IHDR", 13);
    out_bytes(&o, ihdr, 13);
    chunk_end(&o);

    size_t row = (size_t)w * 3, raw = (size_t)h * (row + 1);
    size_t blocks = (raw + 65534) / 65535;
    chunk_begin(&o, "IDAT", (uint32_t)(2 + raw + 5 * blocks + 4));
    static const uint8_t zhdr[2] = {0x78, 0x01};
    out_bytes(&o, zhdr, 2);
    stored_stream ss = {.o = &o, .block_left = 0, .total_left = raw};
    for (int y = 0; y < h; y++) {
        static const uint8_t filter0 = 0;
        int src = bottom_up ? h - 1 - y : y;
        stored_bytes(&ss, &filter0, 1);
        stored_bytes(&ss, rgb + (size_t)src * row, row);
    }
    uint8_t ad[4];
    put32(ad, (o.b << 16) | o.a);
    out_bytes(&o, ad, 4);
    chunk_end(&o);
    chunk_begin(&o, "IEND", 0);
    chunk_end(&o);
    if (fclose(f) != 0)
        o.err = 1;
    return o.err ? -1 : 0;
}

int gfx_png_read(const char *path, uint8_t **rgb_out, int *w_out, int *h_out)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return -1;
    uint8_t sig[8], h8[8];
    int w = 0, h = 0;
    uint8_t *rgb = NULL;
    size_t row = 0, got = 0, raw_total = 0; /* bytes of the filtered stream consumed */
    size_t block_left = 0;
    int in_zlib = 0, ok = 0;
    if (fread(sig, 1, 8, f) != 8 || memcmp(sig, "\x89PNG\r\n\x1a\n", 8) != 0)
        goto out;
    for (;;) {
        if (fread(h8, 1, 8, f) != 8)
            goto out;
        uint32_t len = get32(h8);
        if (memcmp(h8 + 4, "IHDR", 4) == 0) {
            uint8_t d[13];
            if (len != 13 || fread(d, 1, 13, f) != 13)
                goto out;
            w = (int)get32(d);
            h = (int)get32(d + 4);
            if (w <= 0 || h <= 0 || w > 16384 || h > 16384 || d[8] != 8 || d[9] != 2 || d[12] != 0)
                goto out;
            row = (size_t)w * 3;
            raw_total = (size_t)h * (row + 1);
            rgb = malloc(row * (size_t)h);
            if (!rgb)
                goto out;
            if (fseek(f, 4, SEEK_CUR) != 0)
                goto out;
        } else if (memcmp(h8 + 4, "IDAT", 4) == 0 && rgb) {
            uint32_t left = len;
            if (!in_zlib) {
                uint8_t z[2];
                if (left < 2 || fread(z, 1, 2, f) != 2)
                    goto out;
                left -= 2;
                in_zlib = 1;
            }
            while (left > 0 && got < raw_total) {
                if (block_left == 0) {
                    uint8_t bh[5];
                    if (left < 5 || fread(bh, 1, 5, f) != 5 || (bh[0] & 6) != 0)
                        goto out;
                    left -= 5;
                    block_left = (size_t)bh[1] | (size_t)bh[2] << 8;
                    continue;
                }
                int c = fgetc(f);
                if (c == EOF)
                    goto out;
                left--;
                block_left--;
                size_t y = got / (row + 1), x = got % (row + 1);
                if (x == 0) {
                    if (c != 0)
                        goto out; /* only filter 0 */
                } else {
                    rgb[y * row + x - 1] = (uint8_t)c;
                }
                got++;
            }
            if (fseek(f, (long)left + 4, SEEK_CUR) != 0)
                goto out;
        } else if (memcmp(h8 + 4, "IEND", 4) == 0) {
            ok = rgb && got == raw_total;
            goto out;
        } else {
            if (fseek(f, (long)len + 4, SEEK_CUR) != 0)
                goto out;
        }
    }
out:
    fclose(f);
    if (!ok) {
        free(rgb);
        return -1;
    }
    *rgb_out = rgb;
    *w_out = w;
    *h_out = h;
    return 0;
}
