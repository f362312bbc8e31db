/*
 * events_json.c: the one writer of the JSON-lines events, used by crane-sim (its runs and
 * --replay) and by crane-client --events. Each event type has one field layout, chosen here
 * from the type's name, so a line reads the same whichever program wrote it; the table of
 * layouts is docs/crane-sim.md, "Events (JSON lines)". Formatting only, into the caller's
 * buffer.
 *
 * common/ sits below protocol/, so the server's event types are known here only by their
 * names ("signal", "wind_set"); the simulation's by sim_event_name().
 *
 * Display names are whatever bytes a client sent the server, so every string goes through
 * sim_utf8_repair() before it is escaped: a line is valid UTF-8, and so valid JSON, whatever
 * a name holds.
 */
#include "sim.h"

#include <inttypes.h>
#include <stdio.h>
#include <string.h>

/* The longest type, a or b the writer takes, in bytes: sim_event's, msg_event's and
 * rec_event's texts are 2 * SIM_ID_LEN + 1. */
#define TEXT_MAX 255

/* Every line whose strings are at most 2 * SIM_ID_LEN + 1 bytes fits SIM_EVENT_JSON_MAX:
 * about 160 bytes of keys and punctuation, seven numbers of at most 24 characters, and
 * four strings (type, a, b and a signal's name) of at most 6 characters per byte ("\u001f")
 * plus their quotes. */
_Static_assert(SIM_EVENT_JSON_MAX >= 160 + 7 * 24 + 4 * (6 * (2 * SIM_ID_LEN + 1) + 2),
               "SIM_EVENT_JSON_MAX holds the longest line of short texts");

typedef struct {
    char *buf;
    size_t cap, len;
    int overflow; /* sticky: once a piece does not fit, the rest is skipped */
} line_buf;

static void put(line_buf *lb, const char *s)
{
    size_t n = strlen(s);
    if (lb->overflow || n >= lb->cap - lb->len) {
        lb->overflow = 1;
        return;
    }
    memcpy(lb->buf + lb->len, s, n + 1);
    lb->len += n;
}

/* The result of one of common's formatters that wrote at the end of the line. */
static void took(line_buf *lb, int n)
{
    if (lb->overflow || n < 0)
        lb->overflow = 1;
    else
        lb->len += (size_t)n;
}

static void put_str(line_buf *lb, const char *s)
{
    char fixed[3 * TEXT_MAX + 1]; /* each byte may become U+FFFD, 3 bytes */
    if (lb->overflow || strlen(s ? s : "") > TEXT_MAX ||
        sim_utf8_repair(fixed, sizeof fixed, s ? s : "") < 0) {
        lb->overflow = 1;
        return;
    }
    took(lb, sim_json_string(lb->buf + lb->len, lb->cap - lb->len, fixed));
}

static void put_num(line_buf *lb, double v)
{
    if (!lb->overflow)
        took(lb, sim_json_number(lb->buf + lb->len, lb->cap - lb->len, v));
}

static void put_point(line_buf *lb, vec3 p)
{
    put(lb, ",\"point\":[");
    put_num(lb, p.x);
    put(lb, ",");
    put_num(lb, p.y);
    put(lb, ",");
    put_num(lb, p.z);
    put(lb, "]");
}

static void put_field(line_buf *lb, const char *key, double v)
{
    put(lb, ",\"");
    put(lb, key);
    put(lb, "\":");
    put_num(lb, v);
}

/* Which extra fields follow tick, t, type, a and b. */
typedef enum {
    EXTRA_VALUE,     /* value: every type not named below, and any added later */
    EXTRA_NONE,      /* collision_end: the world reports no point for a separation */
    EXTRA_COLLISION, /* point, speed_mps */
    EXTRA_COMPLETE,  /* point (the load's centre of mass when it settled), error_m */
    EXTRA_CAPACITY,  /* capacity_pct */
    EXTRA_SIGNAL,    /* name, modifier, line */
    EXTRA_WIND,      /* speed_mps, direction_rad (point.x) */
} extras;

static extras extras_of(const char *type)
{
    for (int k = 0; k < EV__COUNT; k++) {
        if (strcmp(type, sim_event_name((event_type)k)) != 0)
            continue;
        switch ((event_type)k) {
        case EV_COLLISION:
            return EXTRA_COLLISION;
        case EV_COLLISION_END:
            return EXTRA_NONE;
        case EV_COMPLETE:
            return EXTRA_COMPLETE;
        case EV_OVERLOAD_WARNING:
        case EV_OVERLOAD_CUTOUT:
        case EV_OVERLOAD_CLEAR:
            return EXTRA_CAPACITY;
        case EV_LIMIT_REACHED:
        case EV__COUNT:
            return EXTRA_VALUE;
        }
    }
    /* The server's, which common/ knows only by name (protocol/errors.c names them). */
    if (strcmp(type, "signal") == 0)
        return EXTRA_SIGNAL;
    if (strcmp(type, "wind_set") == 0)
        return EXTRA_WIND;
    return EXTRA_VALUE;
}

/* A signal's b is the signal, then its modifier after a space ("LOWER MOVE_SLOWLY"), then
 * " to CRANE" when it is to one crane, as the server relays it and crane-sim records it;
 * name, modifier and to are its words. */
static void put_signal(line_buf *lb, const char *b, int line)
{
    char name[TEXT_MAX + 1], mod[TEXT_MAX + 1];
    size_t n = strcspn(b, " ");
    if (n > TEXT_MAX) {
        lb->overflow = 1;
        return;
    }
    memcpy(name, b, n);
    name[n] = '\0';
    put(lb, ",\"name\":");
    put_str(lb, name);
    const char *rest = b[n] == ' ' ? b + n + 1 : b + n;
    const char *to = strncmp(rest, "to ", 3) == 0 ? rest : strstr(rest, " to ");
    size_t m = to ? (size_t)(to - rest) : strlen(rest);
    if (m > 0 && m <= TEXT_MAX) {
        memcpy(mod, rest, m);
        mod[m] = '\0';
        put(lb, ",\"modifier\":");
        put_str(lb, mod);
    }
    if (to && to[to == rest ? 3 : 4]) {
        put(lb, ",\"to\":");
        put_str(lb, to + (to == rest ? 3 : 4));
    }
    if (line > 0) {
        char num[16];
        snprintf(num, sizeof num, "%d", line);
        put(lb, ",\"line\":");
        put(lb, num);
    }
}

int sim_event_json(char *buf, size_t cap, const sim_event_line *e)
{
    line_buf lb = {buf, cap, 0, cap == 0};
    const char *type = e->type ? e->type : "unknown";
    const char *b = e->b ? e->b : "";
    char num[48];
    if (e->seq > 0) {
        snprintf(num, sizeof num, "{\"seq\":%" PRIu32 ",", e->seq);
        put(&lb, num);
    } else {
        put(&lb, "{");
    }
    snprintf(num, sizeof num, "\"tick\":%" PRIu64 ",\"t\":", e->tick);
    put(&lb, num);
    put_num(&lb, e->t);
    put(&lb, ",\"type\":");
    put_str(&lb, type);
    put(&lb, ",\"a\":");
    put_str(&lb, e->a);
    put(&lb, ",\"b\":");
    put_str(&lb, b);
    switch (extras_of(type)) {
    case EXTRA_VALUE:
        put_field(&lb, "value", e->value);
        break;
    case EXTRA_NONE:
        break;
    case EXTRA_COLLISION:
        put_point(&lb, e->point);
        put_field(&lb, "speed_mps", e->value);
        break;
    case EXTRA_COMPLETE:
        put_point(&lb, e->point);
        put_field(&lb, "error_m", e->value);
        break;
    case EXTRA_CAPACITY:
        put_field(&lb, "capacity_pct", e->value);
        break;
    case EXTRA_SIGNAL:
        put_signal(&lb, b, e->line);
        break;
    case EXTRA_WIND:
        put_field(&lb, "speed_mps", e->value);
        put_field(&lb, "direction_rad", e->point.x);
        break;
    }
    put(&lb, "}");
    if (cap > 0 && lb.overflow)
        buf[0] = '\0';
    return lb.overflow ? -1 : (int)lb.len;
}

/* Length of the well-formed UTF-8 sequence at p (RFC 3629: no overlong forms, no
 * surrogates, nothing above U+10FFFF), or 0 when there is none; *bad is then the length of
 * its longest invalid start (at least 1), which becomes one U+FFFD as Unicode recommends
 * (its "maximal subpart"). A NUL ends a sequence as any other wrong byte does. */
static size_t utf8_sequence(const unsigned char *p, size_t *bad)
{
    unsigned c = p[0], lo = 0x80, hi = 0xBF;
    size_t n;
    if (c < 0x80)
        return 1;
    if (c >= 0xC2 && c <= 0xDF) {
        n = 2;
    } else if (c >= 0xE0 && c <= 0xEF) {
        n = 3;
        lo = c == 0xE0 ? 0xA0 : 0x80; /* E0 80..9F would be overlong */
        hi = c == 0xED ? 0x9F : 0xBF; /* ED A0..BF would be a surrogate */
    } else if (c >= 0xF0 && c <= 0xF4) {
        n = 4;
        lo = c == 0xF0 ? 0x90 : 0x80; /* F0 80..8F would be overlong */
        hi = c == 0xF4 ? 0x8F : 0xBF; /* F4 90.. would be above U+10FFFF */
    } else {
        *bad = 1; /* a continuation byte, C0, C1 (overlong) or F5..FF */
        return 0;
    }
    for (size_t i = 1; i < n; i++) {
        if (p[i] < lo || p[i] > hi) {
            *bad = i;
            return 0;
        }
        lo = 0x80;
        hi = 0xBF;
    }
    return n;
}

int sim_utf8_repair(char *buf, size_t cap, const char *s)
{
    static const char replacement[] = "\xEF\xBF\xBD"; /* U+FFFD */
    const unsigned char *p = (const unsigned char *)s;
    size_t len = 0;
    while (*p) {
        size_t bad = 0, n = utf8_sequence(p, &bad);
        const char *from = n ? (const char *)p : replacement;
        size_t k = n ? n : sizeof replacement - 1;
        if (len + k >= cap) {
            if (cap > 0)
                buf[0] = '\0';
            return -1;
        }
        memcpy(buf + len, from, k);
        len += k;
        p += n ? n : bad;
    }
    if (cap == 0)
        return -1;
    buf[len] = '\0';
    return (int)len;
}
