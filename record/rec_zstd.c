/*
 * rec_zstd.c: the one file of the project that includes zstd.h. It compresses and
 * decompresses whole buffers (a chunk's payload, the header's scenario JSON) with a context
 * made when the writer or reader is made.
 *
 * Frames are magicless and carry no checksum, no content size and no dictionary id: the
 * chunk around them has its own CRC-32 and raw length, so those would be bytes paid twice,
 * in every chunk. These are zstd's "experimental" parameters (ZSTD_STATIC_LINKING_ONLY); the
 * symbols are exported by Debian's libzstd 1.5 and have been stable since 1.4.
 *
 * The compressor is a static context: its workspace, sized by zstd's own estimate for the
 * parameters below, is allocated once here, and zstd promises never to allocate or resize
 * with it, so a writer allocates nothing after rec_writer_open(). Level 3 with a window of
 * 2^16 (a chunk's records are at most 64 kB, a keyframe 6 kB) and match tables of 2^14 needs
 * 402 kB; zstd's defaults for level 3 would take 1.3 MB, with hundreds of sessions each
 * recording. The ratio on chunks of this size is the same (within 1 % on test_record's).
 */
#define ZSTD_STATIC_LINKING_ONLY
#include "record_local.h"

#include <stdio.h>
#include <stdlib.h>
#include <zstd.h>

struct rec_zstd {
    ZSTD_CCtx *c;
    void *workspace;
    ZSTD_DCtx *d;
};

static const struct {
    ZSTD_cParameter p;
    int value;
} cparams[] = {
    {ZSTD_c_compressionLevel, 3},
    {ZSTD_c_windowLog, 16},
    {ZSTD_c_hashLog, 14},
    {ZSTD_c_chainLog, 14},
    {ZSTD_c_format, ZSTD_f_zstd1_magicless},
    {ZSTD_c_checksumFlag, 0},
    {ZSTD_c_contentSizeFlag, 0},
    {ZSTD_c_dictIDFlag, 0},
};

static rec_zstd *compressor_create(int stream);

rec_zstd *rec__zstd_compressor_create(void)
{
    return compressor_create(0);
}

rec_zstd *rec__zstd_stream_compressor_create(void)
{
    return compressor_create(1);
}

/* A stream keeps its window and buffers in the workspace too, so it needs a larger one. */
static rec_zstd *compressor_create(int stream)
{
    rec_zstd *z = calloc(1, sizeof *z);
    ZSTD_CCtx_params *params = ZSTD_createCCtxParams();
    if (!z || !params)
        goto fail;
    for (size_t i = 0; i < sizeof cparams / sizeof cparams[0]; i++)
        if (ZSTD_isError(ZSTD_CCtxParams_setParameter(params, cparams[i].p, cparams[i].value)))
            goto fail;
    /* The data stream compresses a second of records at a time against what went before:
     * small inputs, so a strong level costs little (docs/recording.md, "Sizes"), and it
     * packs a gamepad's every-tick levers 1.3x tighter than level 3. The window, hash and
     * chain limits above keep its memory that of level 3. */
    if (stream && ZSTD_isError(ZSTD_CCtxParams_setParameter(params, ZSTD_c_compressionLevel,
                                                            REC_STREAM_LEVEL)))
        goto fail;
    size_t size = stream ? ZSTD_estimateCStreamSize_usingCCtxParams(params)
                         : ZSTD_estimateCCtxSize_usingCCtxParams(params);
    if (ZSTD_isError(size) || !(z->workspace = malloc(size)))
        goto fail;
    z->c = ZSTD_initStaticCCtx(z->workspace, size);
    if (!z->c || ZSTD_isError(ZSTD_CCtx_setParametersUsingCCtxParams(z->c, params)))
        goto fail;
    ZSTD_freeCCtxParams(params);
    return z;
fail:
    ZSTD_freeCCtxParams(params);
    rec__zstd_destroy(z);
    return NULL;
}

rec_zstd *rec__zstd_decompressor_create(void)
{
    rec_zstd *z = calloc(1, sizeof *z);
    if (!z || !(z->d = ZSTD_createDCtx()) ||
        ZSTD_isError(ZSTD_DCtx_setParameter(z->d, ZSTD_d_format, ZSTD_f_zstd1_magicless)) ||
        ZSTD_isError(ZSTD_DCtx_setParameter(z->d, ZSTD_d_windowLogMax, 23))) {
        rec__zstd_destroy(z);
        return NULL;
    }
    return z;
}

void rec__zstd_destroy(rec_zstd *z)
{
    if (!z)
        return;
    /* A static context lives inside its workspace: freeing the workspace frees it. */
    free(z->workspace);
    ZSTD_freeDCtx(z->d);
    free(z);
}

size_t rec__zstd_bound(size_t n)
{
    return ZSTD_compressBound(n);
}

size_t rec__zstd_compress(rec_zstd *z, void *dst, size_t cap, const void *src, size_t n)
{
    if (!z || !z->c || n == 0)
        return 0;
    size_t r = ZSTD_compress2(z->c, dst, cap, src, n);
    if (ZSTD_isError(r) || r >= n)
        return 0;
    return r;
}

int rec__zstd_decompress(rec_zstd *z, void *dst, size_t raw_len, const void *src, size_t n,
                         char *why, size_t whylen)
{
    size_t r = ZSTD_decompressDCtx(z->d, dst, raw_len, src, n);
    if (ZSTD_isError(r)) {
        snprintf(why, whylen, "zstd: %s", ZSTD_getErrorName(r));
        return -1;
    }
    if (r != raw_len) {
        snprintf(why, whylen, "zstd: %zu bytes where the chunk says %zu", r, raw_len);
        return -1;
    }
    return 0;
}

size_t rec__zstd_stream(rec_zstd *z, void *dst, size_t cap, const void *src, size_t n)
{
    if (!z || !z->c || n == 0)
        return 0;
    ZSTD_outBuffer out = {dst, cap, 0};
    ZSTD_inBuffer in = {src, n, 0};
    /* e_flush ends the block here, so the chunk decodes in full, and keeps the frame
     * going: the next chunk's matches and entropy tables may use this one's. */
    for (;;) {
        size_t left = ZSTD_compressStream2(z->c, &out, &in, ZSTD_e_flush);
        if (ZSTD_isError(left))
            return 0;
        if (left == 0 && in.pos == in.size)
            return out.pos;
        if (out.pos == out.size)
            return 0;
    }
}

int rec__zstd_unstream(rec_zstd *z, void *dst, size_t raw_len, const void *src, size_t n, char *why,
                       size_t whylen)
{
    ZSTD_outBuffer out = {dst, raw_len, 0};
    ZSTD_inBuffer in = {src, n, 0};
    while (in.pos < in.size) {
        size_t r = ZSTD_decompressStream(z->d, &out, &in);
        if (ZSTD_isError(r)) {
            snprintf(why, whylen, "zstd stream: %s", ZSTD_getErrorName(r));
            return -1;
        }
        if (out.pos == out.size && in.pos < in.size) {
            /* A flushed block is whole: nothing of this chunk may be left over. */
            uint8_t extra;
            ZSTD_outBuffer more = {&extra, 1, 0};
            r = ZSTD_decompressStream(z->d, &more, &in);
            if (ZSTD_isError(r) || more.pos > 0) {
                snprintf(why, whylen, "zstd stream: more than the %zu bytes the chunk says",
                         raw_len);
                return -1;
            }
        }
    }
    if (out.pos != raw_len) {
        snprintf(why, whylen, "zstd stream: %zu bytes where the chunk says %zu", out.pos, raw_len);
        return -1;
    }
    return 0;
}
