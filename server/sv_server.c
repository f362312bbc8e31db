/*
 * sv_server.c: the server's logic above the transport. It owns the sessions and one
 * client record per transport slot, runs the handshake (hello -> welcome or reject), and
 * dispatches every message a joined client sends to what it may do: operators move their
 * crane, signal persons signal, instructors command, everybody acknowledges snapshots.
 * Everything else is dropped and counted per client; a client that keeps sending garbage
 * is kicked. Times come in as arguments; the transport is a table of callbacks, so tests
 * drive all of it without sockets.
 */
#include "server_local.h"

#include <arpa/inet.h>
#include <inttypes.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void sv_config_defaults(sv_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->bind = "0.0.0.0";
    cfg->port = PROTO_DEFAULT_PORT;
    cfg->tick_hz = 60;
    cfg->snapshot_hz = 20;
    cfg->operator_hz = 0;
    cfg->max_sessions = 64;
    cfg->max_clients = 256;
    cfg->max_per_address = 8;
    cfg->rate_limit = 200;
    cfg->udp_batch = 1;
    cfg->data_dir = "crane-data";
    cfg->record = 1;
    cfg->debriefs = 1;
    cfg->time_scale = 1;
}

int sv_server_send(sv_server *srv, int slot, int channel, const uint8_t *buf, size_t len)
{
    if (!srv->tr.send)
        return -1;
    return srv->tr.send(srv->tr.ctx, slot, channel, buf, len);
}

/* The session's link (sv_session_link): what sv_session.c may ask of the server. */
static int link_send(void *ctx, int slot, int channel, const uint8_t *buf, size_t len)
{
    return sv_server_send(ctx, slot, channel, buf, len);
}

static void link_reject(void *ctx, int slot, int reason, const char *text, int announce)
{
    sv_server_reject(ctx, slot, reason, text, announce);
}

static void link_to_lobby(void *ctx, int slot)
{
    sv_server_to_lobby(ctx, slot);
}

static uint32_t link_rtt(void *ctx, int slot)
{
    const sv_server *srv = ctx;
    return srv->tr.rtt_ms ? srv->tr.rtt_ms(srv->tr.ctx, slot) : 0;
}

/* The server takes session s: it is listed and reaches its members through this server. */
static void hold_session(sv_server *srv, sv_session *s)
{
    s->link = (sv_session_link){.ctx = srv,
                                .send = link_send,
                                .reject = link_reject,
                                .to_lobby = link_to_lobby,
                                .rtt_ms = link_rtt};
    srv->sessions[srv->n_sessions++] = s;
}

/* Finds the seat for one --codes item in the first session. */
static int apply_code_spec(sv_session *s, const sv_code_spec *cs, char *err, size_t errlen)
{
    for (int i = 0; i < s->n_seats; i++) {
        sv_seat *seat = &s->seats[i];
        if (seat->role != cs->role)
            continue;
        if (cs->role == ROLE_OPERATOR) {
            if (cs->crane[0]) {
                if (strcmp(s->sc->cranes[seat->crane].id, cs->crane) != 0)
                    continue;
            } else if (s->sc->n_cranes > 1) {
                snprintf(err, errlen,
                         "--codes: %s has %d cranes: name the crane (operator:CRANE=CODE)", s->path,
                         s->sc->n_cranes);
                return SV_ECODES;
            }
        }
        snprintf(seat->code, sizeof seat->code, "%s", cs->code);
        return 0;
    }
    snprintf(err, errlen, "--codes: %s has no crane '%s'", s->path, cs->crane);
    return SV_ECODES;
}

static int seat_code_in_use(const sv_server *srv, const char *code)
{
    for (int i = 0; i < srv->n_sessions; i++)
        if (sv_session_find_code(srv->sessions[i], code) >= 0)
            return 1;
    return 0;
}

/* A seat's code or the admin code. */
static int code_in_use(const sv_server *srv, const char *code)
{
    return (srv->admin_code[0] && sv_codes_equal(srv->admin_code, code)) ||
           seat_code_in_use(srv, code);
}

static void print_session_seats(const sv_server *srv, const sv_session *s, FILE *out);

static int welcome_size(sv_server *srv, const sv_session *s)
{
    msg_welcome w = {.client_id = 0xffffffffu,
                     .role = ROLE_INSTRUCTOR,
                     .crane = -1,
                     .session_id = s->id,
                     .tick_hz = (uint16_t)srv->tick_hz,
                     .snapshot_hz = (uint16_t)srv->tick_hz,
                     .dt = s->sc->dt,
                     .tick = 0xffffffffu,
                     .scenario = s->json,
                     .scenario_len = (uint32_t)s->json_len};
    return proto_encode_welcome(srv->welcome_buf, PROTO_MAX_WELCOME, &w);
}

/* The server without sessions: rates, limits and the client table from cfg. Returns NULL
 * with err filled and *exit_code set. */
static sv_server *server_alloc(const sv_config *cfg, const sv_transport *tr, char *err,
                               size_t errlen, int *exit_code)
{
    *exit_code = SV_EXIT_USAGE;
    if (cfg->n_scenarios > cfg->max_sessions) {
        snprintf(err, errlen, "%d scenarios but --max-sessions %d", cfg->n_scenarios,
                 cfg->max_sessions);
        return NULL;
    }
    if (cfg->n_scenarios + cfg->n_replays > cfg->max_sessions) {
        snprintf(err, errlen, "%d sessions but --max-sessions %d",
                 cfg->n_scenarios + cfg->n_replays, cfg->max_sessions);
        return NULL;
    }
    if (!(cfg->tick_hz >= 1 && cfg->tick_hz <= 1000) || !(cfg->snapshot_hz > 0) ||
        cfg->max_clients < 1 || cfg->max_clients > 4095) {
        snprintf(err, errlen, "bad rates or limits");
        return NULL;
    }
    *exit_code = SV_EXIT_RUNTIME;
    sv_server *srv = calloc(1, sizeof *srv);
    if (!srv) {
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    srv->cfg = *cfg;
    if (tr)
        srv->tr = *tr;
    srv->tick_hz = (uint32_t)lround(cfg->tick_hz);
    srv->tick_s = 1.0 / (double)srv->tick_hz;
    /* Faster than real time (a test or a rehearsed plan), a client the machine does not run
     * for a moment is not a lost operator: the deadman waits 1 s of wall time there. */
    srv->deadman_ms = cfg->time_scale > 1 ? (uint64_t)llround(1000.0 * cfg->time_scale)
                                          : (uint64_t)SV_DEADMAN_MS;
    double op = cfg->operator_hz > 0 ? cfg->operator_hz : (double)srv->tick_hz;
    srv->operator_hz = (uint32_t)lround(fmin(op, (double)srv->tick_hz));
    srv->snapshot_hz = (uint32_t)lround(fmin(cfg->snapshot_hz, (double)srv->tick_hz));
    if (srv->operator_hz < 1)
        srv->operator_hz = 1;
    if (srv->snapshot_hz < 1)
        srv->snapshot_hz = 1;
    srv->max_clients = cfg->max_clients;
    srv->max_packet = PROTO_MAX_WELCOME;
    srv->next_client_id = 1;
    srv->clients = calloc((size_t)srv->max_clients, sizeof *srv->clients);
    srv->welcome_buf = malloc(PROTO_MAX_WELCOME);
    srv->joins = malloc(sizeof *srv->joins);
    if (srv->joins)
        sv_limiter_join_init(srv->joins);
    if (!srv->clients || !srv->welcome_buf || !srv->joins) {
        snprintf(err, errlen, "out of memory");
        sv_server_destroy(srv);
        return NULL;
    }
    for (int i = 0; i < srv->max_clients; i++) {
        srv->clients[i].session = -1;
        srv->clients[i].seat_session = -1;
    }
    *exit_code = SV_EXIT_OK;
    return srv;
}

/* The sessions of --scenario and --replay, ids from 1, each with a welcome that fits.
 * Returns 0, or -1 with err filled. */
static int open_sessions(sv_server *srv, char *err, size_t errlen)
{
    const sv_config *cfg = &srv->cfg;
    for (int i = 0; i < cfg->n_scenarios + cfg->n_replays; i++) {
        uint32_t id = (uint32_t)(i + 1);
        sv_session *s =
            i < cfg->n_scenarios
                ? sv_session_create(id, cfg->scenarios[i], err, errlen)
                : sv_replay_create(id, cfg->replays[i - cfg->n_scenarios], 0, err, errlen);
        if (!s)
            return -1;
        hold_session(srv, s);
        int n = welcome_size(srv, s);
        if (n < 0) {
            snprintf(err, errlen,
                     "%s: the resolved scenario (%zu bytes) does not fit a welcome "
                     "(%d bytes at most)",
                     s->path, s->json_len, PROTO_MAX_WELCOME);
            return -1;
        }
        if ((size_t)n > srv->max_welcome)
            srv->max_welcome = (size_t)n;
    }
    return 0;
}

/* --codes: the admin's code and the first session's seats named there. Returns 0, or
 * SV_ECODES with err filled. */
static int apply_codes(sv_server *srv, char *err, size_t errlen)
{
    char seat_codes[1024] = "";
    if (srv->cfg.codes && sv_args_split_admin(srv->cfg.codes, seat_codes, sizeof seat_codes,
                                              srv->admin_code, err, errlen) != 0)
        return SV_ECODES;
    if (!seat_codes[0])
        return 0;
    sv_code_spec specs[SV_MAX_CODE_SPECS];
    int n = 0;
    if (sv_codes_parse(seat_codes, specs, SV_MAX_CODE_SPECS, &n, err, errlen) != 0)
        return SV_ECODES;
    if (srv->n_sessions == 0) {
        snprintf(err, errlen, "--codes given but no --scenario");
        return SV_ECODES;
    }
    for (int i = 0; i < n; i++)
        if (apply_code_spec(srv->sessions[0], &specs[i], err, errlen) != 0)
            return SV_ECODES;
    return 0;
}

/* A random code for every seat without one, and for the admin when --codes gave none, each
 * unlike every other. Returns 0, SV_ECODES (the admin's code is a seat's) or SV_ERANDOM,
 * with err filled. */
static int assign_random_codes(sv_server *srv, char *err, size_t errlen)
{
    for (int i = 0; i < srv->n_sessions; i++) {
        sv_session *s = srv->sessions[i];
        for (int k = 0; k < s->n_seats; k++) {
            if (s->seats[k].code[0])
                continue;
            char code[PROTO_CODE_LEN + 1];
            do {
                if (sv_codes_random(code) != 0) {
                    snprintf(err, errlen, "getrandom failed");
                    return SV_ERANDOM;
                }
            } while (code_in_use(srv, code));
            snprintf(s->seats[k].code, sizeof s->seats[k].code, "%s", code);
        }
    }
    if (srv->admin_code[0] && seat_code_in_use(srv, srv->admin_code)) {
        snprintf(err, errlen, "--codes: the admin code is also a seat's code");
        return SV_ECODES;
    }
    while (!srv->admin_code[0]) {
        if (sv_codes_random(srv->admin_code) != 0) {
            snprintf(err, errlen, "getrandom failed");
            return SV_ERANDOM;
        }
        if (seat_code_in_use(srv, srv->admin_code))
            srv->admin_code[0] = '\0';
    }
    return 0;
}

sv_server *sv_server_create(const sv_config *cfg, const sv_transport *tr, char *err, size_t errlen,
                            int *exit_code)
{
    sv_server *srv = server_alloc(cfg, tr, err, errlen, exit_code);
    if (!srv)
        return NULL;
    *exit_code = SV_EXIT_USAGE;
    if (cfg->record)
        sv_record_open_catalog(srv);
    if (open_sessions(srv, err, errlen) != 0) {
        sv_server_destroy(srv);
        return NULL;
    }
    sv_library_init(srv);
    int rc = apply_codes(srv, err, errlen);
    if (rc == 0)
        rc = assign_random_codes(srv, err, errlen);
    if (rc != 0) {
        if (rc == SV_ERANDOM)
            *exit_code = SV_EXIT_RUNTIME;
        sv_server_destroy(srv);
        return NULL;
    }
    for (int i = 0; i < srv->n_sessions; i++)
        if (!srv->sessions[i]->player)
            sv_record_start(srv, srv->sessions[i], 0, NULL, 0);
    *exit_code = SV_EXIT_OK;
    return srv;
}

int sv_server_find_session(const sv_server *srv, uint32_t id)
{
    for (int i = 0; i < srv->n_sessions; i++)
        if (srv->sessions[i]->id == id)
            return i;
    return -1;
}

int sv_server_add_session(sv_server *srv, sv_session *s, char *err, size_t errlen)
{
    if (srv->n_sessions >= srv->cfg.max_sessions || srv->n_sessions >= SV_MAX_SCENARIOS) {
        snprintf(err, errlen, "the server has its %d sessions (--max-sessions)",
                 srv->cfg.max_sessions);
        return -1;
    }
    int n = welcome_size(srv, s);
    if (n < 0 || (size_t)n > srv->max_packet) {
        snprintf(err, errlen, "%s: its scenario does not fit this server's largest packet",
                 s->path);
        return -1;
    }
    uint32_t id = 0;
    for (int i = 0; i < srv->n_sessions; i++)
        if (srv->sessions[i]->id > id)
            id = srv->sessions[i]->id;
    s->id = id + 1;
    for (int k = 0; k < s->n_seats; k++) {
        char code[PROTO_CODE_LEN + 1];
        do {
            if (sv_codes_random(code) != 0) {
                snprintf(err, errlen, "getrandom failed");
                return -1;
            }
        } while (code_in_use(srv, code));
        snprintf(s->seats[k].code, sizeof s->seats[k].code, "%s", code);
    }
    hold_session(srv, s);
    if ((size_t)n > srv->max_welcome)
        srv->max_welcome = (size_t)n;
    if (srv->out)
        print_session_seats(srv, s, srv->out);
    return srv->n_sessions - 1;
}

void sv_server_destroy(sv_server *srv)
{
    if (!srv)
        return;
    /* Nobody is told any more (sv_server_shutdown told them, with the scores): what the
     * sessions still say at their end goes to their recordings only. */
    srv->tr.send = NULL;
    for (int i = 0; i < srv->n_sessions; i++) {
        sv_assess_finish(srv, srv->sessions[i]);
        sv_record_finish(srv, srv->sessions[i]);
    }
    if (srv->n_debrief_queue > 0)
        sv_debrief_spawn(srv->debrief_queue, srv->n_debrief_queue);
    free(srv->debrief_queue);
    sv_catalog_close(srv->catalog);
    for (int i = 0; i < srv->n_sessions; i++)
        sv_session_destroy(srv->sessions[i]);
    free(srv->clients);
    free(srv->welcome_buf);
    free(srv->joins);
    free(srv);
}

static void print_session_seats(const sv_server *srv, const sv_session *s, FILE *out)
{
    (void)srv;
    for (int k = 0; k < s->n_seats; k++) {
        const sv_seat *seat = &s->seats[k];
        fprintf(out, "seat %" PRIu32 " %s %s %s\n", s->id, proto_role_name(seat->role),
                seat->crane >= 0 ? s->sc->cranes[seat->crane].id : "-", seat->code);
    }
    fflush(out);
}

void sv_server_print_seats(const sv_server *srv, FILE *out)
{
    fprintf(out, "admin %s\n", srv->admin_code);
    for (int i = 0; i < srv->n_sessions; i++)
        print_session_seats(srv, srv->sessions[i], out);
}

int sv_server_client_count(const sv_server *srv)
{
    int n = 0;
    for (int i = 0; i < srv->max_clients; i++)
        if (srv->clients[i].state != SV_CL_FREE)
            n++;
    return n;
}

static void role_text(const sv_server *srv, const sv_client *cl, char *out, size_t len)
{
    if (cl->role == ROLE_OPERATOR && cl->seat_session >= 0)
        snprintf(out, len, "operator/%s",
                 srv->sessions[cl->seat_session]->sc->cranes[cl->crane].id);
    else
        snprintf(out, len, "%s", proto_role_name(cl->role));
}

/* Takes a client out of the session it watches and gives up the seat it holds. */
static void detach(sv_server *srv, int slot, int announce)
{
    sv_client *cl = &srv->clients[slot];
    char role[64];
    role_text(srv, cl, role, sizeof role);
    if (cl->seat_session >= 0) {
        sv_session *hs = srv->sessions[cl->seat_session];
        sv_seat *seat = &hs->seats[cl->seat];
        if (seat->occupied > 0)
            seat->occupied--;
        if (cl->role == ROLE_OPERATOR && hs->crane[cl->crane].operator_slot == slot) {
            const sv_crane_ctl *cc = &hs->crane[cl->crane];
            if (cc->n_due > 0)
                fprintf(stderr,
                        "client %" PRIu32 " '%s': crane %s: %" PRIu64 " ticked frames applied, %" PRIu64
                        " after their tick (at most %" PRIu32 " ticks late)\n",
                        cl->id, cl->name, hs->sc->cranes[cl->crane].id, cc->n_due, cc->n_late,
                        cc->late_max);
            sv_input_operator_left(&hs->crane[cl->crane]);
            if (announce && hs->active) {
                sv_session_remove_member(hs, slot);
                sv_session_emit(srv, hs, PEV_OPERATOR_LOST, hs->sc->cranes[cl->crane].id, "",
                                v3(0, 0, 0), 0);
            }
        }
        cl->seat_session = -1;
    }
    if (cl->session >= 0) {
        sv_session *s = srv->sessions[cl->session];
        sv_session_remove_member(s, slot);
        cl->session = -1;
        if (announce && s->active) {
            sv_session_emit(srv, s, PEV_ROLE_LEFT, cl->name, role, v3(0, 0, 0), 0);
            sv_session_send_roster(srv, s);
        }
    }
}

static void log_counters(const sv_client *cl, const char *what)
{
    fprintf(stderr,
            "client %" PRIu32 " '%s' (%s) %s: %" PRIu64 " messages, %" PRIu64 " bad, %" PRIu64
            " unauthorised, %" PRIu64 " stale; sent %" PRIu64 " snapshots, %" PRIu64 " events\n",
            cl->id, cl->name, cl->addr, what, cl->n_msgs, cl->n_bad, cl->n_unauth, cl->n_stale,
            cl->n_snapshots, cl->n_events);
}

void sv_server_reject(sv_server *srv, int slot, int reason, const char *text, int announce)
{
    sv_client *cl = &srv->clients[slot];
    if (cl->state == SV_CL_FREE || cl->state == SV_CL_CLOSING)
        return;
    msg_reject r;
    memset(&r, 0, sizeof r);
    r.reason = (uint8_t)reason;
    snprintf(r.text, sizeof r.text, "%s", text);
    uint8_t buf[192];
    int n = proto_encode_reject(buf, sizeof buf, &r);
    if (n > 0)
        sv_server_send(srv, slot, PROTO_CH_CONTROL, buf, (size_t)n);
    if (!cl->quiet)
        fprintf(stderr, "%s: rejected (%d): %s\n", cl->addr, reason, text);
    detach(srv, slot, announce);
    cl->state = SV_CL_CLOSING;
    if (srv->tr.disconnect)
        srv->tr.disconnect(srv->tr.ctx, slot);
}

/* The IPv4 address of "A.B.C.D:PORT" in network order, 0 when it is not one. */
static uint32_t addr_ip(const char *addr)
{
    char ip[64];
    snprintf(ip, sizeof ip, "%s", addr);
    char *colon = strchr(ip, ':');
    if (colon)
        *colon = 0;
    struct in_addr a;
    return inet_pton(AF_INET, ip, &a) == 1 ? a.s_addr : 0;
}

int sv_server_join_refused(sv_server *srv, int slot, uint64_t now_ms)
{
    sv_client *cl = &srv->clients[slot];
    uint64_t wait = 0;
    int why = sv_limiter_join_check(srv->joins, cl->ip, now_ms, &wait);
    if (why == SV_JOIN_OK)
        return 0;
    char text[96];
    unsigned s = (unsigned)((wait + 999) / 1000);
    if (why == SV_JOIN_SERVER_BUSY)
        snprintf(text, sizeof text, "too many wrong codes on this server: try again in %u s", s);
    else
        snprintf(text, sizeof text, "too many wrong codes from this address: try again in %u s",
                 s);
    cl->quiet = 1;
    sv_server_reject(srv, slot, REJECT_RATE_LIMITED, text, 0);
    return 1;
}

void sv_server_wrong_code(sv_server *srv, int slot, const char *text, uint64_t now_ms)
{
    sv_client *cl = &srv->clients[slot];
    sv_limiter_join_wrong(srv->joins, cl->ip, now_ms);
    cl->quiet = 1;
    sv_server_reject(srv, slot, REJECT_BAD_CODE, text, 0);
}

void sv_server_on_connect(sv_server *srv, int slot, const char *addr, uint64_t now_ms)
{
    if (slot < 0 || slot >= srv->max_clients)
        return;
    sv_client *cl = &srv->clients[slot];
    memset(cl, 0, sizeof *cl);
    cl->state = SV_CL_PENDING;
    cl->id = srv->next_client_id++;
    if (srv->next_client_id == 0)
        srv->next_client_id = 1;
    snprintf(cl->addr, sizeof cl->addr, "%s", addr ? addr : "?");
    cl->session = -1;
    cl->seat_session = -1;
    cl->crane = -1;
    cl->connect_ms = now_ms;
    cl->bad_window_ms = now_ms;
    cl->ip = addr_ip(cl->addr);
    /* No line yet: a guesser makes a connection per code, and the join limiter sums those
     * up; the join, a reject for any other reason, or a hello timeout names the address. */
    if (srv->shutting_down)
        sv_server_reject(srv, slot, REJECT_SHUTDOWN, "server shutting down", 0);
}

void sv_server_on_disconnect(sv_server *srv, int slot, uint64_t now_ms)
{
    (void)now_ms;
    if (slot < 0 || slot >= srv->max_clients)
        return;
    sv_client *cl = &srv->clients[slot];
    if (cl->state == SV_CL_FREE)
        return;
    detach(srv, slot, !srv->shutting_down);
    if (!cl->quiet)
        log_counters(cl, "disconnected");
    cl->state = SV_CL_FREE;
}

/* Counts a message that could not be decoded or made no sense; kicks the client when it
 * sent more than SV_BAD_LIMIT of them within SV_BAD_WINDOW_MS. */
static void note_bad(sv_server *srv, int slot, uint64_t now_ms, const char *what, int err)
{
    sv_client *cl = &srv->clients[slot];
    cl->n_bad++;
    if (now_ms - cl->bad_window_ms > SV_BAD_WINDOW_MS) {
        cl->bad_window_ms = now_ms;
        cl->bad_in_window = 0;
    }
    cl->bad_in_window++;
    if (cl->n_bad <= 5 || cl->n_bad % 100 == 0)
        fprintf(stderr, "%s: client %" PRIu32 ": bad %s (%s), %" PRIu64 " so far\n", cl->addr,
                cl->id, what, err ? proto_strerror(err) : "not allowed", cl->n_bad);
    if (cl->bad_in_window > SV_BAD_LIMIT && cl->state == SV_CL_JOINED)
        sv_server_reject(srv, slot, REJECT_KICKED, "too many malformed messages", 1);
}

static void sanitize_name(char *name, uint32_t id)
{
    /* Ill-formed UTF-8 becomes U+FFFD (str(N) is UTF-8 on the wire, and every client would
     * otherwise get the bytes relayed), cut back to PROTO_NAME_LEN bytes on a character
     * boundary. */
    char fixed[3 * PROTO_NAME_LEN + 1];
    if (sim_utf8_repair(fixed, sizeof fixed, name) >= 0) {
        size_t n = strlen(fixed);
        if (n > PROTO_NAME_LEN) {
            n = PROTO_NAME_LEN;
            while (n > 0 && ((unsigned char)fixed[n] & 0xc0) == 0x80)
                n--;
        }
        memcpy(name, fixed, n);
        name[n] = 0;
    }
    for (char *p = name; *p; p++)
        if ((unsigned char)*p < 0x20 || *p == 0x7f)
            *p = '?';
    if (!name[0])
        snprintf(name, PROTO_NAME_LEN + 1, "client-%" PRIu32, id);
}

/* The admin's welcome to the lobby: session 0, no scenario (docs/protocol.md 4.2). */
static void send_lobby_welcome(sv_server *srv, int slot)
{
    sv_client *cl = &srv->clients[slot];
    msg_welcome w = {.client_id = cl->id,
                     .role = ROLE_INSTRUCTOR,
                     .crane = -1,
                     .session_id = PROTO_LOBBY_SESSION,
                     .tick_hz = (uint16_t)srv->tick_hz,
                     .snapshot_hz = (uint16_t)srv->snapshot_hz,
                     .dt = 1.0 / 120.0,
                     .tick = 0,
                     .scenario = "",
                     .scenario_len = 0};
    uint8_t buf[64];
    int n = proto_encode_welcome(buf, sizeof buf, &w);
    if (n > 0)
        sv_server_send(srv, slot, PROTO_CH_CONTROL, buf, (size_t)n);
}

void sv_server_to_lobby(sv_server *srv, int slot)
{
    sv_client *cl = &srv->clients[slot];
    cl->session = -1;
    send_lobby_welcome(srv, slot);
}

static void send_welcome(sv_server *srv, int slot)
{
    sv_client *cl = &srv->clients[slot];
    const sv_session *s = srv->sessions[cl->session];
    msg_welcome w = {.client_id = cl->id,
                     .role = (uint8_t)cl->role,
                     .crane = (int8_t)(cl->session == cl->seat_session ? cl->crane : -1),
                     .session_id = s->id,
                     .tick_hz = (uint16_t)srv->tick_hz,
                     .snapshot_hz = (uint16_t)cl->snap_hz,
                     .dt = s->sc->dt,
                     .tick = sv_session_tick_now(s),
                     .scenario = s->json,
                     .scenario_len = (uint32_t)s->json_len};
    int n = proto_encode_welcome(srv->welcome_buf, PROTO_MAX_WELCOME, &w);
    if (n > 0)
        sv_server_send(srv, slot, PROTO_CH_CONTROL, srv->welcome_buf, (size_t)n);
}

/* Puts a client into session si as a watcher: welcome, role_joined, roster. */
static void enter_session(sv_server *srv, int slot, int si)
{
    sv_client *cl = &srv->clients[slot];
    sv_session *s = srv->sessions[si];
    cl->session = si;
    cl->snap_hz =
        (cl->role == ROLE_OPERATOR && si == cl->seat_session) ? srv->operator_hz : srv->snapshot_hz;
    cl->snap_acc = srv->tick_hz - cl->snap_hz; /* the first snapshot goes out next tick */
    cl->acked_tick = 0;
    memset(cl->sent_tick, 0, sizeof cl->sent_tick);
    sv_session_add_member(s, slot);
    send_welcome(srv, slot);
    sv_session_send_catch_up(s, slot);
    char role[64];
    role_text(srv, cl, role, sizeof role);
    sv_session_emit(srv, s, PEV_ROLE_JOINED, cl->name, role, v3(0, 0, 0), 0);
    sv_session_send_roster(srv, s);
    sv_record_tell(srv, s, slot);
    if (s->player) {
        sv_replay_send_marks(srv, s, slot);
        sv_replay_send_status(srv, s, slot);
    }
}

/* A hello with the admin code: the admin joins the lobby. */
static void join_admin(sv_server *srv, int slot, const msg_hello *h)
{
    sv_client *cl = &srv->clients[slot];
    snprintf(cl->name, sizeof cl->name, "%s", h->name);
    sanitize_name(cl->name, cl->id);
    cl->state = SV_CL_JOINED;
    cl->role = ROLE_INSTRUCTOR;
    cl->admin = 1;
    cl->crane = -1;
    fprintf(stderr, "%s: client %" PRIu32 " '%s' joined as the admin (lobby)\n", cl->addr, cl->id,
            cl->name);
    send_lobby_welcome(srv, slot);
}

/* A hello with any other code: the seat it names, taken over when it is a one-place seat
 * held by another connection, or a reject. */
static void join_seat(sv_server *srv, int slot, const msg_hello *h, uint64_t now_ms)
{
    sv_client *cl = &srv->clients[slot];
    /* A wrong admin code is a wrong join code: the same reject, the same accounting. */
    int si = -1, seat = -1;
    for (int i = 0; i < srv->n_sessions && seat < 0; i++) {
        seat = sv_session_find_code(srv->sessions[i], h->code);
        si = i;
    }
    if (seat < 0) {
        sv_server_wrong_code(srv, slot, "wrong join code", now_ms);
        return;
    }
    sv_session *s = srv->sessions[si];
    sv_seat *st = &s->seats[seat];
    if (!s->active) {
        sv_server_reject(srv, slot, REJECT_SESSION_ENDED, "session ended", 0);
        return;
    }
    int taken_over = st->occupied >= st->capacity && sv_session_take_over(srv, s, seat, slot) == 0;
    if (st->occupied >= st->capacity) {
        char text[96];
        if (st->role == ROLE_OPERATOR)
            snprintf(text, sizeof text, "operator seat of crane %s is taken",
                     s->sc->cranes[st->crane].id);
        else
            snprintf(text, sizeof text, "all %d %s places are taken", st->capacity,
                     proto_role_name(st->role));
        sv_server_reject(srv, slot, REJECT_SEAT_TAKEN, text, 0);
        return;
    }
    if (s->n_members >= SV_MAX_MEMBERS) {
        sv_server_reject(srv, slot, REJECT_SERVER_FULL, "session full", 0);
        return;
    }
    snprintf(cl->name, sizeof cl->name, "%s", h->name);
    sanitize_name(cl->name, cl->id);
    cl->state = SV_CL_JOINED;
    cl->role = st->role;
    cl->crane = st->crane;
    cl->seat_session = si;
    cl->seat = seat;
    st->occupied++;
    if (cl->role == ROLE_OPERATOR)
        sv_input_operator_joined(&s->crane[cl->crane], slot, now_ms);
    char role[64];
    role_text(srv, cl, role, sizeof role);
    fprintf(stderr, "%s: client %" PRIu32 " '%s' joined session %" PRIu32 " as %s\n", cl->addr,
            cl->id, cl->name, s->id, role);
    if (taken_over)
        sv_session_emit(srv, s, PEV_SEAT_TAKEN_OVER, cl->name, role, v3(0, 0, 0), 0);
    enter_session(srv, slot, si);
}

static void handle_hello(sv_server *srv, int slot, int channel, const uint8_t *buf, size_t len,
                         uint64_t now_ms)
{
    sv_client *cl = &srv->clients[slot];
    int is_hello = proto_peek_type(buf, len) == MSG_HELLO;
    if (is_hello && channel != PROTO_CH_CONTROL) {
        cl->n_bad++;
        sv_server_reject(srv, slot, REJECT_MALFORMED, "expected a hello on the control channel", 0);
        return;
    }
    /* The version is read first, at offset 2 in every version, so that a hello of another
     * version is told so whatever its body is. */
    if (is_hello && len >= 4 && (unsigned)(buf[2] | buf[3] << 8) != PROTO_VERSION) {
        char text[96];
        snprintf(text, sizeof text, "protocol version %u not supported; this server accepts %d",
                 (unsigned)(buf[2] | buf[3] << 8), PROTO_VERSION);
        sv_server_reject(srv, slot, REJECT_VERSION, text, 0);
        return;
    }
    msg_hello h;
    int rc = is_hello ? proto_decode_hello(buf, len, &h) : PROTO_ETYPE;
    if (rc != 0) {
        cl->n_bad++;
        sv_server_reject(srv, slot, REJECT_MALFORMED, "expected a hello", 0);
        return;
    }
    if (sv_server_join_refused(srv, slot, now_ms))
        return;
    if (srv->admin_code[0] && sv_codes_equal(h.code, srv->admin_code))
        join_admin(srv, slot, &h);
    else
        join_seat(srv, slot, &h, now_ms);
}

static void send_scenario_list(sv_server *srv, int slot)
{
    msg_scenario_list *l = malloc(sizeof *l);
    uint8_t *buf = malloc(16384);
    if (l && buf && sv_library_list(srv, l) == 0) {
        int n = proto_encode_scenario_list(buf, 16384, l);
        if (n > 0)
            sv_server_send(srv, slot, PROTO_CH_CONTROL, buf, (size_t)n);
    }
    free(l);
    free(buf);
}

static void send_session_info(sv_server *srv, int slot, const sv_session *s)
{
    msg_session_info info;
    sv_session_info(srv, s, srv->clients[slot].admin, &info);
    uint8_t buf[4096];
    int n = proto_encode_session_info(buf, sizeof buf, &info);
    if (n > 0)
        sv_server_send(srv, slot, PROTO_CH_CONTROL, buf, (size_t)n);
}

static void send_session_list(sv_server *srv, int slot)
{
    msg_session_list l;
    memset(&l, 0, sizeof l);
    for (int i = 0; i < srv->n_sessions && l.n < PROTO_MAX_SESSIONS_LISTED; i++) {
        const sv_session *s = srv->sessions[i];
        l.s[l.n].session_id = s->id;
        snprintf(l.s[l.n].scenario, sizeof l.s[l.n].scenario, "%s", s->sc->name);
        l.s[l.n].clients = (uint8_t)s->n_members;
        l.s[l.n].tick = sv_session_tick_now(s);
        l.s[l.n].paused = (uint8_t)(s->paused || !s->active);
        l.n++;
    }
    uint8_t buf[8192];
    int n = proto_encode_session_list(buf, sizeof buf, &l);
    if (n > 0)
        sv_server_send(srv, slot, PROTO_CH_CONTROL, buf, (size_t)n);
    /* Then each listed session's seats, holders and state (codes for the admin only). */
    for (int i = 0; i < srv->n_sessions && i < PROTO_MAX_SESSIONS_LISTED; i++)
        send_session_info(srv, slot, srv->sessions[i]);
}

/* ICMD_JOIN: an instructor watches another session, keeping instructor rights there. */
static int instructor_join(sv_server *srv, int slot, uint32_t session_id)
{
    sv_client *cl = &srv->clients[slot];
    int si = -1;
    for (int i = 0; i < srv->n_sessions; i++)
        if (srv->sessions[i]->id == session_id)
            si = i;
    if (si < 0 || !srv->sessions[si]->active || srv->sessions[si]->n_members >= SV_MAX_MEMBERS)
        return SV_EINVAL;
    if (si == cl->session)
        return 0;
    if (cl->session >= 0) { /* the admin comes from the lobby, not from a session */
        sv_session *old = srv->sessions[cl->session];
        sv_session_remove_member(old, slot);
        char role[64];
        role_text(srv, cl, role, sizeof role);
        sv_session_emit(srv, old, PEV_ROLE_LEFT, cl->name, role, v3(0, 0, 0), 0);
        sv_session_send_roster(srv, old);
    }
    fprintf(stderr, "%s: client %" PRIu32 " '%s' now watches session %" PRIu32 "\n", cl->addr,
            cl->id, cl->name, session_id);
    enter_session(srv, slot, si);
    return 0;
}

/* MSG_INPUT: every client's acknowledgement; the crane's operator also moves it. */
static void on_input(sv_server *srv, int slot, sv_session *s, const uint8_t *buf, size_t len,
                     uint64_t now_ms)
{
    sv_client *cl = &srv->clients[slot];
    msg_input m;
    int rc = proto_decode_input(buf, len, &m);
    if (rc != 0) {
        note_bad(srv, slot, now_ms, "input", rc);
        return;
    }
    if (!s) {
        cl->n_unauth++;
        return;
    }
    sv_session_ack(s, cl, m.ack_tick);
    if (cl->role != ROLE_OPERATOR || cl->session != cl->seat_session || s->player ||
        s->crane[cl->crane].operator_slot != slot) {
        cl->n_unauth++;
        return;
    }
    sv_input_result res;
    if (sv_input_apply(&s->crane[cl->crane], &m, now_ms, sv_session_tick_now(s), &res) != 0) {
        note_bad(srv, slot, now_ms, "input (axis count)", PROTO_ERANGE);
        return;
    }
    /* Redundant copies of applied frames are expected; a message with nothing new
     * (a duplicate, or one overtaken by a later one) is what counts as stale. */
    if (res.applied == 0 && (res.stale > 0 || res.dropped > 0))
        cl->n_stale++;
    for (int i = 0; i < res.invalid; i++)
        note_bad(srv, slot, now_ms,
                 m.ticked ? "input (lever -32768, or a tick before the previous frame's)"
                          : "input (lever -32768)",
                 PROTO_ERANGE);
    if (res.applied > 0 && res.switches_before != s->crane[cl->crane].switches)
        sv_input_announce(srv, s, cl->crane, res.switches_before);
}

/* MSG_SIGNAL from a signal person or an instructor: relayed as a PEV_SIGNAL event. */
static void on_signal(sv_server *srv, int slot, sv_session *s, const uint8_t *buf, size_t len,
                      uint64_t now_ms)
{
    sv_client *cl = &srv->clients[slot];
    msg_signal m;
    int rc = proto_decode_signal(buf, len, &m);
    if (rc != 0) {
        note_bad(srv, slot, now_ms, "signal", rc);
        return;
    }
    if ((cl->role != ROLE_SIGNAL && cl->role != ROLE_INSTRUCTOR) || !s) {
        cl->n_unauth++;
        return;
    }
    const char *name = sim_signal_name(m.signal);
    if (!name) {
        note_bad(srv, slot, now_ms, "signal number", PROTO_ERANGE);
        return;
    }
    if (m.addressed && m.crane >= s->sc->n_cranes) {
        note_bad(srv, slot, now_ms, "signal's crane", PROTO_ERANGE);
        return;
    }
    /* "NAME[ MOVE_SLOWLY][ to CRANE]": a signal to one crane names it (a lift director
     * of a tandem lift). The event's b holds 65 bytes, which only a crane id of more
     * than 28 characters after the longest signal and its modifier overruns (cut). */
    char b[2 * SIM_ID_LEN + 2];
    snprintf(b, sizeof b, "%s%s%s%s", name, m.move_slowly ? " MOVE_SLOWLY" : "",
             m.addressed ? " to " : "", m.addressed ? s->sc->cranes[m.crane].id : "");
    sv_session_emit_signal(srv, s, cl->name, b, m.signal);
}

/* The server's instructor commands (sessions, recordings, joining another session); the
 * rest go to the session watched. Returns 0, or SV_EINVAL when refused. */
static int server_command(sv_server *srv, int slot, sv_session *s, const msg_instructor *m)
{
    sv_client *cl = &srv->clients[slot];
    char why[512];
    int si;
    switch (m->cmd) {
    case ICMD_OPEN_SESSION:
        si = sv_library_open(srv, m->scenario, cl->name, why, sizeof why);
        if (si < 0) {
            fprintf(stderr, "%s: client %" PRIu32 " cannot open '%s': %s\n", cl->addr, cl->id,
                    m->scenario, why);
            return SV_EINVAL;
        }
        send_session_info(srv, slot, srv->sessions[si]);
        return 0;
    case ICMD_LIST_SCENARIOS:
        send_scenario_list(srv, slot);
        return 0;
    case ICMD_END_SESSION:
        si = sv_server_find_session(srv, m->session_id);
        if (si < 0 || !srv->sessions[si]->active)
            return SV_EINVAL;
        sv_session_end(srv, srv->sessions[si], cl->name);
        return 0;
    case ICMD_JOIN:
        return instructor_join(srv, slot, m->session_id);
    case ICMD_LIST_RECORDINGS:
        sv_replay_send_list(srv, slot);
        return 0;
    case ICMD_OPEN_RECORDING:
        si = sv_replay_open_catalog(srv, (int64_t)m->arg, why, sizeof why);
        if (si < 0) {
            fprintf(stderr, "%s: client %" PRIu32 " cannot open recording %" PRIu64 ": %s\n",
                    cl->addr, cl->id, m->arg, why);
            return SV_EINVAL;
        }
        return instructor_join(srv, slot, srv->sessions[si]->id);
    default:
        return s ? sv_session_instructor(srv, s, cl, m) : SV_EINVAL;
    }
}

/* MSG_INSTRUCTOR from an instructor; opening and ending sessions and listing the library
 * take the admin. */
static void on_instructor(sv_server *srv, int slot, sv_session *s, const uint8_t *buf, size_t len,
                          uint64_t now_ms)
{
    sv_client *cl = &srv->clients[slot];
    msg_instructor m;
    int rc = proto_decode_instructor(buf, len, &m);
    if (rc != 0) {
        note_bad(srv, slot, now_ms, "instructor command", rc);
        return;
    }
    if (cl->role != ROLE_INSTRUCTOR) {
        cl->n_unauth++;
        return;
    }
    if ((m.cmd == ICMD_OPEN_SESSION || m.cmd == ICMD_END_SESSION ||
         m.cmd == ICMD_LIST_SCENARIOS) &&
        !cl->admin) {
        /* Opening and ending sessions takes the admin code; a seat's code is not it. */
        cl->n_unauth++;
        fprintf(stderr, "%s: client %" PRIu32 " '%s': %s refused: not the admin\n", cl->addr,
                cl->id, cl->name,
                m.cmd == ICMD_OPEN_SESSION  ? "open session"
                : m.cmd == ICMD_END_SESSION ? "end session"
                                            : "list scenarios");
        return;
    }
    if (server_command(srv, slot, s, &m) != 0)
        note_bad(srv, slot, now_ms, "instructor command", PROTO_ERANGE);
}

static void handle_joined(sv_server *srv, int slot, const uint8_t *buf, size_t len, uint64_t now_ms)
{
    sv_client *cl = &srv->clients[slot];
    /* NULL: the admin in the lobby, who watches no session. */
    sv_session *s = cl->session >= 0 ? srv->sessions[cl->session] : NULL;
    int type = proto_peek_type(buf, len);
    int rc;
    switch (type) {
    case MSG_INPUT:
        on_input(srv, slot, s, buf, len, now_ms);
        return;
    case MSG_ACK: {
        msg_ack m;
        if ((rc = proto_decode_ack(buf, len, &m)) != 0) {
            note_bad(srv, slot, now_ms, "ack", rc);
            return;
        }
        if (s)
            sv_session_ack(s, cl, m.ack_tick);
        return;
    }
    case MSG_SIGNAL:
        on_signal(srv, slot, s, buf, len, now_ms);
        return;
    case MSG_INSTRUCTOR:
        on_instructor(srv, slot, s, buf, len, now_ms);
        return;
    case MSG_LIST_REQUEST:
        if ((rc = proto_decode_list_request(buf, len)) != 0) {
            note_bad(srv, slot, now_ms, "list request", rc);
            return;
        }
        if (cl->role != ROLE_INSTRUCTOR) {
            cl->n_unauth++;
            return;
        }
        send_session_list(srv, slot);
        return;
    default:
        note_bad(srv, slot, now_ms, "message", type < 0 ? type : PROTO_ETYPE);
        return;
    }
}

void sv_server_on_receive(sv_server *srv, int slot, int channel, const uint8_t *buf, size_t len,
                          uint64_t now_ms)
{
    if (slot < 0 || slot >= srv->max_clients)
        return;
    sv_client *cl = &srv->clients[slot];
    cl->n_msgs++;
    switch (cl->state) {
    case SV_CL_PENDING:
        handle_hello(srv, slot, channel, buf, len, now_ms);
        return;
    case SV_CL_JOINED: {
        if (len > PROTO_MAX_CLIENT_MSG) {
            note_bad(srv, slot, now_ms, "oversized message", PROTO_ERANGE);
            return;
        }
        /* Each message type has its channel (docs/protocol.md §1): INPUT and ACK the state
         * channel, the rest the control channel. */
        int type = proto_peek_type(buf, len);
        int want = (type == MSG_INPUT || type == MSG_ACK) ? PROTO_CH_STATE : PROTO_CH_CONTROL;
        if (type > 0 && channel != want) {
            note_bad(srv, slot, now_ms, "message on the wrong channel", 0);
            return;
        }
        handle_joined(srv, slot, buf, len, now_ms);
        return;
    }
    default:
        return;
    }
}

void sv_server_tick(sv_server *srv, uint64_t now_ms)
{
    srv->ticks++;
    for (int i = 0; i < srv->max_clients; i++) {
        sv_client *cl = &srv->clients[i];
        if (cl->state == SV_CL_PENDING && now_ms - cl->connect_ms > SV_HELLO_TIMEOUT_MS) {
            fprintf(stderr, "%s: no hello within %d ms\n", cl->addr, SV_HELLO_TIMEOUT_MS);
            cl->state = SV_CL_CLOSING;
            if (srv->tr.disconnect)
                srv->tr.disconnect(srv->tr.ctx, i);
        }
    }
    if (srv->shutting_down)
        return;
    for (int i = 0; i < srv->n_sessions; i++)
        sv_session_tick(srv, srv->sessions[i], now_ms);
}

void sv_server_shutdown(sv_server *srv)
{
    if (srv->shutting_down)
        return;
    srv->shutting_down = 1;
    for (int i = 0; i < srv->n_sessions; i++) {
        sv_session *s = srv->sessions[i];
        /* the session ends: its last deductions and its score first */
        if (s->active)
            sv_assess_finish(srv, s);
        if (s->active && s->n_members > 0)
            sv_session_emit(srv, s, PEV_SESSION_ENDED, "server", "shutdown", v3(0, 0, 0), 0);
    }
    for (int i = 0; i < srv->max_clients; i++)
        sv_server_reject(srv, i, REJECT_SHUTDOWN, "server shutting down", 0);
}
