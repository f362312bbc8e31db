/*
 * sv_codes.c: join codes. A code decides the session and the role of whoever presents it,
 * so codes are unique across the server. They come from --codes for the first session
 * ("operator:TC1=1111,signal=2222,...") or from getrandom() as 8 characters of a 32-letter
 * alphabet without look-alikes, grouped "XXXX-XXXX" for reading aloud (40 bits; the
 * arithmetic against guessing is in docs/server.md, "Join codes"). Codes compare without
 * regard to case, dashes and spaces, so a code read aloud and typed back matches.
 */
#define _GNU_SOURCE /* getrandom */

#include "server_local.h"

#include <ctype.h>
#include <stdio.h>
#include <string.h>
#include <sys/random.h>

const char *sv_strerror(int err)
{
    switch (err) {
#define SV_ERR_CASE(name, val, text)                                                               \
    case val:                                                                                      \
        return text;
        SV_ERRORS(SV_ERR_CASE)
#undef SV_ERR_CASE
    default:
        return "unknown error";
    }
}

/* No 0/O, no 1/I: the two pairs people confuse when a code is read out or written down. */
static const char alphabet[SV_CODE_ALPHABET + 1] = "23456789ABCDEFGHJKLMNPQRSTUVWXYZ";

int sv_codes_valid(const char *code)
{
    size_t n = strlen(code), chars = 0;
    if (n > PROTO_CODE_LEN)
        return 0;
    for (size_t i = 0; i < n; i++) {
        if (isalnum((unsigned char)code[i]))
            chars++;
        else if (code[i] != '-')
            return 0;
    }
    return chars >= 4;
}

void sv_codes_canonical(const char *code, char out[PROTO_CODE_LEN + 1])
{
    size_t k = 0;
    for (size_t i = 0; code[i] && k < PROTO_CODE_LEN; i++) {
        unsigned char c = (unsigned char)code[i];
        if (c == '-' || c == ' ')
            continue;
        out[k++] = (char)toupper(c);
    }
    out[k] = 0;
}

int sv_codes_equal(const char *a, const char *b)
{
    char ca[PROTO_CODE_LEN + 1], cb[PROTO_CODE_LEN + 1];
    sv_codes_canonical(a, ca);
    sv_codes_canonical(b, cb);
    return ca[0] && strcmp(ca, cb) == 0;
}

static int role_from_word(const char *w, size_t n, proto_role *out)
{
    static const struct {
        const char *name;
        proto_role role;
    } roles[] = {{"operator", ROLE_OPERATOR},
                 {"signal", ROLE_SIGNAL},
                 {"instructor", ROLE_INSTRUCTOR},
                 {"observer", ROLE_OBSERVER}};
    for (size_t i = 0; i < sizeof roles / sizeof roles[0]; i++)
        if (strlen(roles[i].name) == n && memcmp(roles[i].name, w, n) == 0) {
            *out = roles[i].role;
            return 0;
        }
    return -1;
}

int sv_codes_parse(const char *spec, sv_code_spec *out, int max, int *n, char *err, size_t errlen)
{
    *n = 0;
    if (!spec || !*spec) {
        snprintf(err, errlen, "--codes: empty specification");
        return SV_ECODES;
    }
    const char *p = spec;
    int item = 1;
    for (;;) {
        const char *end = strchr(p, ',');
        size_t len = end ? (size_t)(end - p) : strlen(p);
        const char *eq = memchr(p, '=', len);
        if (!eq) {
            snprintf(err, errlen, "--codes: item %d '%.*s': expected ROLE[:CRANE]=CODE", item,
                     (int)len, p);
            return SV_ECODES;
        }
        const char *colon = memchr(p, ':', (size_t)(eq - p));
        size_t role_len = (size_t)((colon ? colon : eq) - p);
        sv_code_spec cs;
        memset(&cs, 0, sizeof cs);
        if (role_from_word(p, role_len, &cs.role) < 0) {
            snprintf(err, errlen,
                     "--codes: item %d: unknown role '%.*s' (operator, signal, instructor, "
                     "observer)",
                     item, (int)role_len, p);
            return SV_ECODES;
        }
        if (colon) {
            size_t cl = (size_t)(eq - colon - 1);
            if (cs.role != ROLE_OPERATOR) {
                snprintf(err, errlen, "--codes: item %d: only operator seats name a crane", item);
                return SV_ECODES;
            }
            if (cl == 0 || cl >= SIM_ID_LEN) {
                snprintf(err, errlen, "--codes: item %d: bad crane id", item);
                return SV_ECODES;
            }
            memcpy(cs.crane, colon + 1, cl);
        }
        size_t code_len = len - (size_t)(eq + 1 - p);
        if (code_len > PROTO_CODE_LEN) {
            snprintf(err, errlen, "--codes: item %d: code longer than %d characters", item,
                     PROTO_CODE_LEN);
            return SV_ECODES;
        }
        memcpy(cs.code, eq + 1, code_len);
        if (!sv_codes_valid(cs.code)) {
            snprintf(err, errlen,
                     "--codes: item %d: code '%s' must be 4 to %d letters or digits (dashes "
                     "allowed between them)",
                     item, cs.code, PROTO_CODE_LEN);
            return SV_ECODES;
        }
        for (int i = 0; i < *n; i++) {
            if (sv_codes_equal(out[i].code, cs.code)) {
                snprintf(err, errlen, "--codes: item %d: code '%s' given twice", item, cs.code);
                return SV_ECODES;
            }
            if (out[i].role == cs.role && strcmp(out[i].crane, cs.crane) == 0) {
                snprintf(err, errlen, "--codes: item %d: seat '%.*s' given twice", item,
                         (int)(eq - p), p);
                return SV_ECODES;
            }
        }
        if (*n >= max) {
            snprintf(err, errlen, "--codes: more than %d items", max);
            return SV_ECODES;
        }
        out[(*n)++] = cs;
        if (!end)
            break;
        p = end + 1;
        item++;
    }
    return 0;
}

int sv_codes_random(char out[PROTO_CODE_LEN + 1])
{
    uint8_t r[SV_CODE_CHARS];
    if (getrandom(r, sizeof r, 0) != (ssize_t)sizeof r)
        return SV_ERANDOM;
    /* 256 is a multiple of 32: the low five bits of a random byte are uniform. */
    size_t k = 0;
    for (int i = 0; i < SV_CODE_CHARS; i++) {
        if (i == SV_CODE_CHARS / 2)
            out[k++] = '-';
        out[k++] = alphabet[r[i] % SV_CODE_ALPHABET];
    }
    out[k] = 0;
    return 0;
}
