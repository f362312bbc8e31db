/*
 * sv_record.c: the recording of a live session and its row in the catalog.
 *
 * A session that starts while recording is on gets a file in DATA_DIR/recordings/ and a
 * catalog row marked running with this process's pid. From then on the session's tick
 * feeds the writer in the order record.h defines (inputs before each step, hash and
 * keyframe after it, operations when an instructor makes them, every event sent), and
 * flushes it once a second, so a kill -9 loses at most that second. The row is finished
 * when the session ends or the server stops; a row whose process died is finished the next
 * time a server starts or the catalog is listed (sv_record_reconcile), from what its file
 * holds.
 *
 * A write error (disk full, a file size limit) stops the recording, not the session: every
 * member gets one recording_stopped event, the log one line, and the row keeps what was
 * flushed. This file reads the wall clock (CLOCK_REALTIME) for the rows' start and end
 * times only; nothing else here depends on it.
 */
#define _POSIX_C_SOURCE 200809L /* clock_gettime, gmtime_r, kill */
#include "server_local.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#ifndef CRANE_BUILD_ID
#define CRANE_BUILD_ID "unknown"
#endif

#define FLUSH_MS 1000

struct sv_recorder {
    rec_writer *wr; /* also in the session's rec_wr, which the steps use */
    sv_rec_entry row;
    int stopped; /* the writer failed and was closed */
    int told;    /* recording_stopped has been sent */
    char why[256];
};

const char *sv_record_build_id(void)
{
    return CRANE_BUILD_ID;
}

/* Copies src into dst (cap bytes), cutting at the end when it does not fit. */
static void copy_text(char *dst, size_t cap, const char *src)
{
    size_t n = strlen(src);
    if (n >= cap)
        n = cap - 1;
    memcpy(dst, src, n);
    dst[n] = '\0';
}

/* The end of a message that fits in an event's field: "FILE: write at offset N: No space
 * left on device" loses its leading parts until it fits, so the reason survives. */
static void copy_reason(char *dst, size_t cap, const char *src)
{
    const char *p = src;
    while (strlen(p) >= cap && strstr(p, ": "))
        p = strstr(p, ": ") + 2;
    copy_text(dst, cap, p);
}

static int64_t wall_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
}

/* Who held which seat, for the catalog: "operator/C1: Ann; signal: Bo, Cy". A name is
 * added once per role. */
static void seats_add(sv_rec_entry *row, const char *name, const char *role)
{
    char *text = row->seats;
    size_t cap = sizeof row->seats;
    char *at = strstr(text, role);
    /* The role's group ends at the next "; " or the end of the text. */
    while (at && !(at == text || (at >= text + 2 && at[-2] == ';')))
        at = strstr(at + 1, role);
    size_t used = strlen(text);
    if (!at) {
        snprintf(text + used, cap - used, "%s%s: %s", used ? "; " : "", role, name);
        return;
    }
    char *end = strstr(at, "; ");
    size_t group_end = end ? (size_t)(end - text) : used;
    /* Already listed under this role? */
    char group[sizeof row->seats];
    snprintf(group, sizeof group, "%.*s", (int)(group_end - (size_t)(at - text)), at);
    char *names = strchr(group, ':');
    for (char *tok = names ? strtok(names + 1, ",") : NULL; tok; tok = strtok(NULL, ","))
        if (strcmp(tok + (tok[0] == ' '), name) == 0)
            return;
    size_t add = strlen(name) + 2;
    if (used + add + 1 > cap)
        return;
    memmove(text + group_end + add, text + group_end, used - group_end + 1);
    memcpy(text + group_end, ", ", 2);
    memcpy(text + group_end + 2, name, strlen(name));
}

static void stop(sv_session *s, const char *why)
{
    struct sv_recorder *r = s->rec;
    if (r->stopped)
        return;
    r->stopped = 1;
    copy_text(r->why, sizeof r->why, why);
    fprintf(stderr, "session %" PRIu32 ": recording stopped: %s\n", s->id, why);
    uint64_t tick = world_get_state(s->w)->tick;
    rec_writer_close(r->wr, tick);
    r->wr = NULL;
    s->rec_wr = NULL;
}

static int ensure_dir(const char *path, char *err, size_t errlen)
{
    if (mkdir(path, 0755) == 0 || errno == EEXIST) {
        struct stat st;
        if (stat(path, &st) == 0 && S_ISDIR(st.st_mode))
            return 0;
        snprintf(err, errlen, "%s: not a directory", path);
        return SV_EIO;
    }
    snprintf(err, errlen, "%s: %s", path, strerror(errno));
    return SV_EIO;
}

void sv_record_start(sv_server *srv, sv_session *s, int64_t parent_id, const char *parent_file,
                     uint64_t parent_step)
{
    if (!srv->cfg.record)
        return;
    struct sv_recorder *r = calloc(1, sizeof *r);
    if (!r) {
        fprintf(stderr, "session %" PRIu32 ": not recorded: out of memory\n", s->id);
        return;
    }
    s->rec = r;
    char err[512];
    if (!srv->catalog) {
        r->stopped = 1;
        char why[600];
        snprintf(why, sizeof why, "the data directory %s cannot be used", srv->data_dir);
        copy_text(r->why, sizeof r->why, why);
        fprintf(stderr, "session %" PRIu32 ": not recorded: %s\n", s->id, r->why);
        return;
    }
    int64_t now = wall_ms();
    time_t secs = (time_t)(now / 1000);
    struct tm tm;
    gmtime_r(&secs, &tm);
    char stamp[32];
    strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &tm);
    sv_rec_entry *row = &r->row;
    row->parent_id = parent_id;
    row->session_id = s->id;
    snprintf(row->scenario, sizeof row->scenario, "%s", s->sc->name);
    snprintf(row->scenario_path, sizeof row->scenario_path, "%s", s->path);
    snprintf(row->file, sizeof row->file, "%s/%s-p%ld-s%" PRIu32 ".crec", srv->recordings_dir,
             stamp, (long)getpid(), s->id);
    row->start_unix_ms = now;
    row->result = SV_REC_RUNNING;
    row->score = NAN; /* until the session's PEV_SCORE */
    row->pid = getpid();

    rec_header h;
    memset(&h, 0, sizeof h);
    h.protocol_version = PROTO_VERSION;
    snprintf(h.build_id, sizeof h.build_id, "%s", sv_record_build_id());
    h.session_id = s->id;
    h.start_unix_ms = (uint64_t)now;
    if (parent_file)
        snprintf(h.parent, sizeof h.parent, "%s", parent_file);
    h.parent_step = parent_step;
    h.tick_hz = (double)srv->tick_hz;
    h.dt = s->sc->dt;
    for (int i = 0; i < s->n_seats && i < REC_MAX_SEATS; i++) {
        h.seats[i].role = (uint8_t)s->seats[i].role;
        h.seats[i].crane = (int8_t)s->seats[i].crane;
        h.seats[i].capacity = (uint8_t)s->seats[i].capacity;
        h.n_seats = i + 1;
    }
    h.scenario_json = s->json;
    h.scenario_len = s->json_len;
    int rc = rec_writer_open(&r->wr, row->file, &h, s->w, &s->in, err, sizeof err);
    if (rc != 0) {
        r->wr = NULL;
        r->stopped = 1;
        copy_text(r->why, sizeof r->why, err);
        fprintf(stderr, "session %" PRIu32 ": not recorded: %s\n", s->id, err);
        return;
    }
    s->rec_wr = r->wr;
    s->rec_flush_ms = 0;
    if (sv_catalog_begin(srv->catalog, row) != 0)
        fprintf(stderr, "session %" PRIu32 ": recording %s is not in the catalog\n", s->id,
                row->file);
    fprintf(stderr, "session %" PRIu32 ": recording to %s (catalog id %" PRId64 ")\n", s->id,
            row->file, row->id);
}

/* The two calls of every step, and sv_record_tick's of every tick, read only the session's
 * rec_wr and rec_flush_ms: a server steps hundreds of sessions between two steps of one, and
 * each line of a session's recorder that a step touches is a miss by then. */
void sv_record_inputs(sv_session *s)
{
    if (s->rec_wr)
        rec_writer_inputs(s->rec_wr, world_get_state(s->w)->tick, &s->in);
}

void sv_record_after_step(sv_session *s)
{
    if (s->rec_wr)
        rec_writer_after_step(s->rec_wr, s->w);
}

void sv_record_op(sv_session *s, const rec_op *op)
{
    if (s->rec && s->rec->wr)
        rec_writer_op(s->rec->wr, world_get_state(s->w)->tick, op);
}

void sv_record_event(sv_session *s, const msg_event *ev)
{
    struct sv_recorder *r = s->rec;
    if (!r)
        return;
    sv_rec_entry *row = &r->row;
    switch (ev->type) {
    case PEV_SIM_BASE + EV_COLLISION:
        row->collisions++;
        break;
    case PEV_SIM_BASE + EV_OVERLOAD_WARNING:
        row->lmi_warnings++;
        break;
    case PEV_SIM_BASE + EV_OVERLOAD_CUTOUT:
        row->lmi_cutouts++;
        break;
    case PEV_ROLE_JOINED:
        seats_add(row, ev->a, ev->b);
        break;
    case PEV_DEDUCTION:
        row->deductions++;
        break;
    case PEV_SCORE:
        row->score = ev->value;
        row->passed = strcmp(ev->a, "pass") == 0;
        break;
    default:
        break;
    }
    if (!r->wr)
        return;
    rec_event re;
    memset(&re, 0, sizeof re);
    re.tick = ev->tick;
    re.seq = ev->seq;
    re.type = ev->type;
    snprintf(re.a, sizeof re.a, "%s", ev->a);
    snprintf(re.b, sizeof re.b, "%s", ev->b);
    re.point = ev->point;
    re.value = ev->value;
    rec_writer_event(r->wr, &re);
}

void sv_record_tell(sv_server *srv, sv_session *s, int slot)
{
    if (!s->rec || !s->rec->stopped)
        return;
    msg_event ev;
    memset(&ev, 0, sizeof ev);
    ev.tick = sv_session_tick_now(s);
    ev.type = PEV_RECORDING_STOPPED;
    copy_reason(ev.b, sizeof ev.b, s->rec->why);
    ev.seq = ++s->event_seq;
    uint8_t buf[512];
    int n = proto_encode_event(buf, sizeof buf, &ev);
    if (n > 0)
        sv_server_send(srv, slot, PROTO_CH_CONTROL, buf, (size_t)n);
}

void sv_record_tick(sv_server *srv, sv_session *s, uint64_t now_ms)
{
    if (s->rec_wr) {
        if (now_ms - s->rec_flush_ms < FLUSH_MS)
            return;
        s->rec_flush_ms = now_ms;
        char msg[256];
        if (rec_writer_flush(s->rec_wr) == 0)
            return;
        rec_writer_error(s->rec_wr, msg, sizeof msg);
        stop(s, msg);
    }
    struct sv_recorder *r = s->rec;
    if (!r)
        return;
    if (r->stopped && !r->told && s->n_members > 0) {
        r->told = 1;
        char b[REC_TEXT_LEN];
        copy_reason(b, sizeof b, r->why);
        sv_session_emit(srv, s, PEV_RECORDING_STOPPED, "", b, v3(0, 0, 0), 0);
    }
}

/* The examiner's deductions into the catalog, beside the row. */
static void store_deductions(sv_catalog *c, int64_t id, const sv_session *s)
{
    if (!s->exam)
        return;
    int n = 0;
    const as_deduction *d = assess_deductions(s->exam, &n);
    sv_rec_deduction *rows = n > 0 ? calloc((size_t)n, sizeof *rows) : NULL;
    if (n > 0 && !rows)
        return;
    for (int i = 0; i < n; i++) {
        rows[i].tick = d[i].tick;
        rows[i].t = (double)d[i].tick * s->sc->dt;
        snprintf(rows[i].kind, sizeof rows[i].kind, "%s", assess_kind_name(d[i].kind));
        rows[i].points = d[i].points;
        snprintf(rows[i].text, sizeof rows[i].text, "%s", d[i].text);
    }
    sv_catalog_set_deductions(c, id, rows, n);
    free(rows);
}

void sv_record_finish(sv_server *srv, sv_session *s)
{
    struct sv_recorder *r = s->rec;
    if (!r)
        return;
    const world_state *st = world_get_state(s->w);
    sv_rec_entry *row = &r->row;
    if (r->wr) {
        row->bytes = (int64_t)rec_writer_bytes(r->wr);
        if (rec_writer_close(r->wr, st->tick) != 0)
            fprintf(stderr, "session %" PRIu32 ": closing %s failed\n", s->id, row->file);
        r->wr = NULL;
        s->rec_wr = NULL;
    }
    if (row->id > 0 && srv->catalog) {
        struct stat sb;
        if (stat(row->file, &sb) == 0)
            row->bytes = (int64_t)sb.st_size;
        row->end_unix_ms = wall_ms();
        row->duration_s = (double)st->tick * s->sc->dt;
        row->result = s->completed ? SV_REC_COMPLETED : SV_REC_NOT_COMPLETED;
        row->pid = 0;
        sv_catalog_update(srv->catalog, row);
        store_deductions(srv->catalog, row->id, s);
    }
    /* The debrief re-simulates the closed file. A stopping server queues them all for one
     * writer (sv_server_destroy); a session that ends while the server runs gets its own. */
    struct stat fb;
    if (srv->cfg.debriefs && row->file[0] && stat(row->file, &fb) == 0) {
        if (!srv->shutting_down) {
            sv_debrief_spawn(&row->file, 1);
        } else {
            void *grown = realloc(srv->debrief_queue,
                                  (size_t)(srv->n_debrief_queue + 1) * sizeof *srv->debrief_queue);
            if (grown) {
                srv->debrief_queue = grown;
                snprintf(srv->debrief_queue[srv->n_debrief_queue++], sizeof *srv->debrief_queue,
                         "%s", row->file);
            }
        }
    }
    free(r);
    s->rec = NULL;
}

/* 1 while a process with this pid exists (another user's counts too). */
static int pid_alive(int64_t pid)
{
    if (pid <= 0)
        return 0;
    return kill((pid_t)pid, 0) == 0 || errno == EPERM;
}

void sv_record_reconcile(sv_catalog *c, int debriefs)
{
    sv_rec_entry *rows = NULL;
    int n = 0;
    if (sv_catalog_list(c, &rows, &n) != 0)
        return;
    /* the recordings of crashed sessions, whose debriefs (of the intact part) one detached
     * writer makes after the loop, as a stopping server's are made */
    char(*crashed)[512] = NULL;
    int n_crashed = 0;
    for (int i = 0; i < n; i++) {
        sv_rec_entry *e = &rows[i];
        if (e->result != SV_REC_RUNNING || pid_alive(e->pid))
            continue;
        rec_reader *rr = NULL;
        char err[512];
        e->result = SV_REC_INCOMPLETE;
        e->pid = 0;
        if (rec_reader_open(&rr, e->file, NULL, err, sizeof err) == 0) {
            const rec_info *in = rec_reader_info(rr);
            const rec_header *h = rec_reader_header(rr);
            e->duration_s = (double)in->last_step * h->dt;
            e->bytes = (int64_t)in->file_bytes;
            e->end_unix_ms = (int64_t)h->start_unix_ms; /* unknown: the start, as a floor */
            int n_ev = 0;
            const rec_event *ev = rec_reader_events(rr, &n_ev);
            e->collisions = e->lmi_warnings = e->lmi_cutouts = e->deductions = 0;
            for (int k = 0; k < n_ev; k++) {
                if (ev[k].type == PEV_SIM_BASE + EV_COLLISION)
                    e->collisions++;
                if (ev[k].type == PEV_SIM_BASE + EV_OVERLOAD_WARNING)
                    e->lmi_warnings++;
                if (ev[k].type == PEV_SIM_BASE + EV_OVERLOAD_CUTOUT)
                    e->lmi_cutouts++;
                if (ev[k].type == PEV_ROLE_JOINED)
                    seats_add(e, ev[k].a, ev[k].b);
                if (ev[k].type == PEV_DEDUCTION)
                    e->deductions++;
            }
            rec_reader_close(rr);
            if (debriefs) {
                void *grown = realloc(crashed, (size_t)(n_crashed + 1) * sizeof *crashed);
                if (grown) {
                    crashed = grown;
                    snprintf(crashed[n_crashed++], sizeof *crashed, "%s", e->file);
                }
            }
        } else {
            fprintf(stderr, "catalog: recording %" PRId64 ": %s\n", e->id, err);
        }
        fprintf(stderr,
                "catalog: recording %" PRId64 " (%s) was left by a process that is gone: "
                "incomplete, %.1f s\n",
                e->id, e->file, e->duration_s);
        sv_catalog_update(c, e);
    }
    free(rows);
    sv_debrief_spawn(crashed, n_crashed);
    free(crashed);
}

int sv_list_recordings(const sv_config *cfg, FILE *out)
{
    sv_catalog *c = NULL;
    char err[512];
    if (sv_catalog_open(&c, cfg->data_dir, err, sizeof err) != 0) {
        fprintf(stderr, "crane-server: --list-recordings: %s\n", err);
        return SV_EXIT_RUNTIME;
    }
    sv_record_reconcile(c, cfg->debriefs);
    sv_rec_entry *rows = NULL;
    int n = 0;
    int rc = sv_catalog_list(c, &rows, &n);
    if (rc == 0)
        sv_catalog_print(out, rows, n, cfg->list_json);
    free(rows);
    sv_catalog_close(c);
    return rc == 0 ? SV_EXIT_OK : SV_EXIT_RUNTIME;
}

int sv_record_open_catalog(sv_server *srv)
{
    char err[512];
    snprintf(srv->data_dir, sizeof srv->data_dir, "%s",
             srv->cfg.data_dir ? srv->cfg.data_dir : "crane-data");
    snprintf(srv->recordings_dir, sizeof srv->recordings_dir, "%s/recordings", srv->data_dir);
    if (ensure_dir(srv->data_dir, err, sizeof err) != 0 ||
        ensure_dir(srv->recordings_dir, err, sizeof err) != 0 ||
        sv_catalog_open(&srv->catalog, srv->data_dir, err, sizeof err) != 0) {
        fprintf(stderr, "crane-server: recording is off: %s\n", err);
        srv->catalog = NULL;
        return SV_EIO;
    }
    sv_record_reconcile(srv->catalog, srv->cfg.debriefs);
    return 0;
}
