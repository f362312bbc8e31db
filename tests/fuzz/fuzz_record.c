/*
 * fuzz_record.c: libFuzzer target for the recording reader and player (record/). Any byte
 * string must either be refused with REC_EFORMAT, REC_EVERSION, REC_ECORRUPT (or
 * REC_ENOMEM) and a terminated "fuzz.rec: offset N: ..." message, or open with consistent
 * info; an opened recording is then played and sought for at most 600 steps in all.
 *
 * Most mutations of a recording break a CRC, and the reader stops there. So every input is
 * also tried a second time with its CRCs recomputed, as a hostile writer would: the header's
 * and every chunk's that the framing leads to. The framing walk below follows
 * docs/recording.md; it only fixes checksums, it decides nothing.
 * Seeds: tests/fuzz/corpus/record/ (written by test_record, see docs/recording.md).
 */
#include "record.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define STEP_BUDGET 600

static uint32_t crc32_bits(const uint8_t *p, size_t n)
{
    uint32_t c = 0xffffffffu;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int k = 0; k < 8; k++)
            c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return ~c;
}

static void put32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

/* LEB128 at *at; 0 when it runs off the end or past 64 bits. */
static int varint(const uint8_t *b, size_t len, size_t *at, uint64_t *v)
{
    *v = 0;
    for (int s = 0; s < 64; s += 7) {
        if (*at >= len)
            return 0;
        uint8_t c = b[(*at)++];
        *v |= (uint64_t)(c & 0x7fu) << s;
        if (!(c & 0x80u))
            return 1;
    }
    return 0;
}

static void fix_crcs(uint8_t *b, size_t len)
{
    if (len < 20)
        return;
    uint32_t hlen =
        (uint32_t)b[12] | (uint32_t)b[13] << 8 | (uint32_t)b[14] << 16 | (uint32_t)b[15] << 24;
    if (hlen > len - 20)
        return;
    put32(b + 16 + hlen, crc32_bits(b, 16 + (size_t)hlen));
    size_t at = 16 + (size_t)hlen + 4;
    while (at < len) {
        size_t c0 = at;
        uint8_t b0 = b[at++];
        uint64_t stored, x;
        if ((b0 & 0xf0u) != 0xa0u || !varint(b, len, &at, &stored))
            return;
        if ((b0 & 0x04u) && !varint(b, len, &at, &x))
            return;
        if ((b0 & 0x08u) && !varint(b, len, &at, &x))
            return;
        if (!varint(b, len, &at, &x) || stored > len - at || len - at - stored < 4)
            return;
        at += (size_t)stored;
        put32(b + at, crc32_bits(b + c0, at - c0));
        at += 4;
    }
}

static void exercise(const uint8_t *b, size_t n)
{
    rec_reader *r = (rec_reader *)&r; /* must become NULL on failure */
    char err[256];
    memset(err, 'x', sizeof err);
    int rc = rec_reader_open_mem(&r, b, n, "fuzz.rec", "fuzz-build", err, sizeof err);
    if (!memchr(err, '\0', sizeof err))
        abort();
    if (rc != 0) {
        if (r != NULL ||
            (rc != REC_EFORMAT && rc != REC_EVERSION && rc != REC_ECORRUPT && rc != REC_ENOMEM))
            abort();
        if (rc != REC_ENOMEM && strncmp(err, "fuzz.rec: offset ", 17) != 0)
            abort();
        return;
    }
    const rec_info *info = rec_reader_info(r);
    const rec_header *h = rec_reader_header(r);
    if (info->last_step < info->first_step || info->n_chunks < 0 || info->n_events < 0 ||
        (info->closed && info->damaged) || !memchr(info->damage, '\0', sizeof info->damage) ||
        !h->scenario_json || h->scenario_json[h->scenario_len] != '\0' || !(h->dt > 0))
        abort();
    int ne = 0;
    const rec_event *ev = rec_reader_events(r, &ne);
    if (ne != info->n_events)
        abort();
    for (int i = 1; i < ne; i++)
        if (ev[i].tick < ev[i - 1].tick)
            abort();

    rec_player *p = NULL;
    if (rec_player_create(&p, r, err, sizeof err) == 0) {
        const uint64_t first = info->first_step, last = info->last_step;
        uint64_t span = last - first < STEP_BUDGET / 3 ? last - first : STEP_BUDGET / 3;
        rec_step_result res;
        int budget = STEP_BUDGET / 3;
        while (budget-- > 0 && rec_player_advance(p, &res) == 0) {
            if (res.n_events < 0 || rec_player_step_now(p) > last ||
                world_get_state(rec_player_world(p))->tick != rec_player_step_now(p))
                abort();
            for (int i = 0; i < res.n_events; i++)
                if (res.events[i].tick != rec_player_step_now(p))
                    abort();
        }
        /* Two seeks inside the first third, each at most STEP_BUDGET / 3 steps of work. */
        uint64_t t1 = first + (n % (span + 1)), t2 = first + ((n / 7) % (span + 1));
        if (rec_player_seek(p, t1) != 0 || rec_player_step_now(p) != t1 ||
            rec_player_seek(p, t2) != 0 || rec_player_step_now(p) != t2)
            abort();
        if (last < UINT64_MAX && rec_player_seek(p, last + 1) != REC_ERANGE)
            abort();
        if (rec_player_divergences(p) < 0)
            abort();
        rec_player_destroy(p);
    } else if (p != NULL || !memchr(err, '\0', sizeof err)) {
        abort();
    }
    rec_reader_close(r);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    exercise(data, size);
    uint8_t *copy = malloc(size ? size : 1);
    if (!copy)
        return 0;
    if (size)
        memcpy(copy, data, size);
    fix_crcs(copy, size);
    if (size && memcmp(copy, data, size) != 0)
        exercise(copy, size);
    free(copy);
    return 0;
}
