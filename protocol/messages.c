/*
 * messages.c: every message except the snapshot (snapshot.c): handshake (hello, welcome,
 * reject), operator input and acks, events, hand signals, instructor commands, the
 * session list and the roster. Each encoder refuses with PROTO_EINVAL what its decoder
 * would refuse, so whatever encodes also decodes to the same struct.
 *
 * Every message is byte-aligned. Notation: u8/u16/u32 little-endian, i8 two's complement,
 * f32/f64 IEEE 754 little-endian, var = LEB128 varint, svar = zigzag varint,
 * str(N) = var length (<= N) + that many UTF-8 bytes, no NUL, no terminator.
 *
 *  all:        u8 magic 0x43 | u8 type
 *  HELLO 1:    u16 version | str(16) code | str(32) name
 *              (version stays at offset 2 in every protocol version)
 *  WELCOME 2:  u32 client_id | u8 role | i8 crane | u32 session_id | u16 tick_hz |
 *              u16 snapshot_hz | f64 dt | u32 tick | var scenario_len | scenario bytes
 *  REJECT 3:   u8 reason | str(127) text
 *  INPUT 4:    var ack_tick | u8 n_axes | u8 n_frames (bit 7: ticked, bits 0-6: 1..4) |
 *              n_frames x { var seq (frame 0) or var gap = previous seq - seq (>= 1) |
 *                           [ticked: var tick (frame 0) or var previous tick - tick (>= 0)] |
 *                           n_axes x i16 lever | var switches (SIM_SW_KNOWN bits only,
 *                           heave field 0..2) }
 *  ACK 5:      var ack_tick
 *  EVENT 7:    var seq | var tick | u8 type | str(65) a | str(65) b |
 *              svar x mm | svar y mm | svar z mm | f32 value
 *  SIGNAL 8:   u8 signal | u8 move_slowly
 *  INSTR 9:    u8 cmd | var session_id | SET_WIND: 4 x f32 | FAULT: u8 fault (bit 7:
 *              announced), i8 crane |
 *              SEEK, OPEN_RECORDING: var arg | SPEED: f32 speed |
 *              NEXT_EVENT, PREV_EVENT: u8 event_type
 *  LISTREQ 10: (nothing)
 *  SESSIONS 11: u8 n | n x { var session_id | str(95) scenario | u8 clients | var tick |
 *                            u8 paused }
 *  ROSTER 12:  u8 n | n x { var client_id | u8 role | i8 crane | str(32) name | u16 rtt_ms }
 *  REPLAY_STATUS 13: var step | var first_step | var last_step | f64 dt | f32 speed |
 *              u8 playing | var divergences | var recording_id
 *  REPLAY_MARKS 14:  var n | n x { var step gap (from the previous mark, the first from 0) |
 *                                  u8 type }
 *  RECORDINGS 15: u8 n | n x { var id | str(95) scenario | var start_unix_s |
 *                              f32 duration_s | u8 result }
 *  REPLAY_DEDUCTIONS 19: var n | n x { var step gap (from the previous one, the first from
 *                                       0) | f32 points | str(65) rule | str(65) text }
 */
#include "protocol_local.h"

#include <math.h>
#include <string.h>

#define EVENT_STR_MAX (2 * SIM_ID_LEN + 1)
#define REJECT_STR_MAX 127
#define MAX_WIND_MPS 100.0f

static int writer_open(proto_writer *w, uint8_t *buf, size_t cap, const void *m)
{
    if (!buf || !m)
        return PROTO_EINVAL;
    proto_writer_init(w, buf, cap);
    return 0;
}

static int crane_ok(int crane)
{
    return crane >= -1 && crane < SIM_MAX_CRANES;
}

static int role_ok(unsigned role)
{
    return role <= ROLE_OBSERVER;
}

/* Finishes a decode: the sticky error, else PROTO_ETRAILING for bytes left over. */
static int reader_done(proto_reader *r)
{
    return proto_reader_finish(r);
}

/* ---------------------------------------------------------------------------------------- */

int proto_encode_hello(uint8_t *buf, size_t cap, const msg_hello *m)
{
    proto_writer w;
    int rc = writer_open(&w, buf, cap, m);
    if (rc)
        return rc;
    proto__write_header(&w, MSG_HELLO);
    proto__write_u16(&w, m->version);
    proto_write_string(&w, m->code, PROTO_CODE_LEN);
    proto_write_string(&w, m->name, PROTO_NAME_LEN);
    return proto__writer_result(&w);
}

int proto_decode_hello(const uint8_t *buf, size_t len, msg_hello *m)
{
    proto_reader r;
    if (!m)
        return PROTO_EINVAL;
    memset(m, 0, sizeof *m);
    int rc = proto__read_header(&r, buf, len, MSG_HELLO);
    if (rc)
        return rc;
    m->version = proto__read_u16(&r);
    proto_read_string(&r, m->code, sizeof m->code, PROTO_CODE_LEN);
    proto_read_string(&r, m->name, sizeof m->name, PROTO_NAME_LEN);
    return reader_done(&r);
}

/* ---------------------------------------------------------------------------------------- */

static int welcome_ok(const msg_welcome *m)
{
    return role_ok(m->role) && crane_ok(m->crane) && m->tick_hz >= 1 && m->snapshot_hz >= 1 &&
           isfinite(m->dt) && m->dt > 0.0 && m->scenario_len <= PROTO_MAX_WELCOME;
}

int proto_encode_welcome(uint8_t *buf, size_t cap, const msg_welcome *m)
{
    proto_writer w;
    int rc = writer_open(&w, buf, cap, m);
    if (rc)
        return rc;
    if (!welcome_ok(m) || (m->scenario_len && !m->scenario))
        return PROTO_EINVAL;
    /* The whole message must fit PROTO_MAX_WELCOME. */
    if (cap > PROTO_MAX_WELCOME)
        w.cap = PROTO_MAX_WELCOME;
    proto__write_header(&w, MSG_WELCOME);
    proto__write_u32(&w, m->client_id);
    proto__write_u8(&w, m->role);
    proto__write_u8(&w, (uint8_t)m->crane);
    proto__write_u32(&w, m->session_id);
    proto__write_u16(&w, m->tick_hz);
    proto__write_u16(&w, m->snapshot_hz);
    proto__write_f64(&w, m->dt);
    proto__write_u32(&w, m->tick);
    proto_write_varint(&w, m->scenario_len);
    proto__write_bytes(&w, m->scenario, m->scenario_len);
    return proto__writer_result(&w);
}

int proto_decode_welcome(const uint8_t *buf, size_t len, msg_welcome *m)
{
    proto_reader r;
    if (!m)
        return PROTO_EINVAL;
    memset(m, 0, sizeof *m);
    m->scenario = "";
    int rc = proto__read_header(&r, buf, len, MSG_WELCOME);
    if (rc)
        return rc;
    m->client_id = proto__read_u32(&r);
    m->role = proto__read_u8(&r);
    m->crane = (int8_t)proto__read_u8(&r);
    m->session_id = proto__read_u32(&r);
    m->tick_hz = proto__read_u16(&r);
    m->snapshot_hz = proto__read_u16(&r);
    m->dt = proto__read_f64(&r);
    m->tick = proto__read_u32(&r);
    m->scenario_len = proto__read_varint_max(&r, PROTO_MAX_WELCOME);
    if (!r.error && !welcome_ok(m))
        proto__reader_fail(&r, PROTO_ERANGE);
    const uint8_t *p = proto__read_span(&r, m->scenario_len);
    if (p && m->scenario_len)
        m->scenario = (const char *)p;
    return reader_done(&r);
}

/* ---------------------------------------------------------------------------------------- */

int proto_encode_reject(uint8_t *buf, size_t cap, const msg_reject *m)
{
    proto_writer w;
    int rc = writer_open(&w, buf, cap, m);
    if (rc)
        return rc;
    if (m->reason == 0)
        return PROTO_EINVAL;
    proto__write_header(&w, MSG_REJECT);
    proto__write_u8(&w, m->reason);
    proto_write_string(&w, m->text, REJECT_STR_MAX);
    return proto__writer_result(&w);
}

int proto_decode_reject(const uint8_t *buf, size_t len, msg_reject *m)
{
    proto_reader r;
    if (!m)
        return PROTO_EINVAL;
    memset(m, 0, sizeof *m);
    int rc = proto__read_header(&r, buf, len, MSG_REJECT);
    if (rc)
        return rc;
    m->reason = proto__read_u8(&r);
    if (!r.error && m->reason == 0)
        proto__reader_fail(&r, PROTO_ERANGE);
    proto_read_string(&r, m->text, sizeof m->text, REJECT_STR_MAX);
    return reader_done(&r);
}

/* ---------------------------------------------------------------------------------------- */

static int input_ok(const msg_input *m)
{
    if (m->n_axes > SIM_MAX_AXES || m->n_frames < 1 || m->n_frames > PROTO_INPUT_REDUNDANCY)
        return 0;
    for (int f = 0; f < m->n_frames; f++) {
        if (f > 0 && m->frames[f].seq >= m->frames[f - 1].seq)
            return 0; /* newest first, strictly decreasing */
        if (m->ticked && f > 0 && m->frames[f].tick > m->frames[f - 1].tick)
            return 0; /* a newer frame is never meant for an earlier tick */
        for (int a = 0; a < m->n_axes; a++)
            if (m->frames[f].lever[a] < -32767)
                return 0;
        if (!sim_switches_valid(m->frames[f].switches))
            return 0;
    }
    return 1;
}

int proto_encode_input(uint8_t *buf, size_t cap, const msg_input *m)
{
    proto_writer w;
    int rc = writer_open(&w, buf, cap, m);
    if (rc)
        return rc;
    if (!input_ok(m) || m->ticked > 1)
        return PROTO_EINVAL;
    proto__write_header(&w, MSG_INPUT);
    proto_write_varint(&w, m->ack_tick);
    proto__write_u8(&w, m->n_axes);
    proto__write_u8(&w, (uint8_t)(m->n_frames | (m->ticked ? PROTO_INPUT_TICKED : 0u)));
    for (int f = 0; f < m->n_frames; f++) {
        const proto_input_frame *fr = &m->frames[f];
        proto_write_varint(&w, f == 0 ? fr->seq : m->frames[f - 1].seq - fr->seq);
        if (m->ticked)
            proto_write_varint(&w, f == 0 ? fr->tick : m->frames[f - 1].tick - fr->tick);
        for (int a = 0; a < m->n_axes; a++)
            proto__write_u16(&w, (uint16_t)fr->lever[a]);
        proto_write_varint(&w, fr->switches);
    }
    return proto__writer_result(&w);
}

int proto_decode_input(const uint8_t *buf, size_t len, msg_input *m)
{
    proto_reader r;
    if (!m)
        return PROTO_EINVAL;
    memset(m, 0, sizeof *m);
    int rc = proto__read_header(&r, buf, len, MSG_INPUT);
    if (rc)
        return rc;
    m->ack_tick = proto__read_varint_max(&r, UINT32_MAX);
    m->n_axes = proto__read_u8(&r);
    uint8_t nf = proto__read_u8(&r);
    m->ticked = (uint8_t)((nf & PROTO_INPUT_TICKED) ? 1 : 0);
    m->n_frames = (uint8_t)(nf & ~PROTO_INPUT_TICKED);
    if (!r.error &&
        (m->n_axes > SIM_MAX_AXES || m->n_frames < 1 || m->n_frames > PROTO_INPUT_REDUNDANCY))
        proto__reader_fail(&r, PROTO_ERANGE);
    for (int f = 0; f < m->n_frames && !r.error; f++) {
        proto_input_frame *fr = &m->frames[f];
        if (f == 0) {
            fr->seq = proto__read_varint_max(&r, UINT32_MAX);
        } else {
            uint32_t prev = m->frames[f - 1].seq;
            uint32_t gap = proto__read_varint_max(&r, prev);
            if (!r.error && gap == 0)
                proto__reader_fail(&r, PROTO_ERANGE);
            fr->seq = prev - gap;
        }
        if (m->ticked) {
            /* Frame 0's tick, then each older frame's distance below the one before it (0 when
             * two frames are meant for the same tick), never below tick 0. */
            if (f == 0)
                fr->tick = proto__read_varint_max(&r, UINT32_MAX);
            else
                fr->tick = m->frames[f - 1].tick -
                           proto__read_varint_max(&r, m->frames[f - 1].tick);
        }
        for (int a = 0; a < m->n_axes; a++) {
            fr->lever[a] = (int16_t)proto__read_u16(&r);
            if (fr->lever[a] < -32767)
                proto__reader_fail(&r, PROTO_ERANGE);
        }
        /* An unknown bit or heave mode 3 is refused, not ignored: a client that means a
         * switch this server does not have must not have it silently dropped. */
        fr->switches = proto__read_varint_max(&r, UINT32_MAX);
        if (!r.error && !sim_switches_valid(fr->switches))
            proto__reader_fail(&r, PROTO_ERANGE);
    }
    return reader_done(&r);
}

int proto_encode_ack(uint8_t *buf, size_t cap, const msg_ack *m)
{
    proto_writer w;
    int rc = writer_open(&w, buf, cap, m);
    if (rc)
        return rc;
    proto__write_header(&w, MSG_ACK);
    proto_write_varint(&w, m->ack_tick);
    return proto__writer_result(&w);
}

int proto_decode_ack(const uint8_t *buf, size_t len, msg_ack *m)
{
    proto_reader r;
    if (!m)
        return PROTO_EINVAL;
    memset(m, 0, sizeof *m);
    int rc = proto__read_header(&r, buf, len, MSG_ACK);
    if (rc)
        return rc;
    m->ack_tick = proto__read_varint_max(&r, UINT32_MAX);
    return reader_done(&r);
}

/* ---------------------------------------------------------------------------------------- */

static int event_type_ok(unsigned t)
{
    return t < EV__COUNT || (t >= PEV_SIGNAL && t <= PEV_GUST) || t == PEV_DEDUCTION ||
           t == PEV_SCORE || t == PEV_SEAT_TAKEN_OVER || t == PEV_HORN;
}

/* Metres to whole millimetres, saturated to int32 (NaN -> 0). */
static int32_t mm_of(double m)
{
    double x = m * 1000.0;
    if (!(x == x))
        return 0;
    if (x >= (double)INT32_MAX)
        return INT32_MAX;
    if (x <= (double)INT32_MIN)
        return INT32_MIN;
    return (int32_t)lround(x);
}

int proto_encode_event(uint8_t *buf, size_t cap, const msg_event *m)
{
    proto_writer w;
    int rc = writer_open(&w, buf, cap, m);
    if (rc)
        return rc;
    if (!event_type_ok(m->type) || !isfinite(m->value))
        return PROTO_EINVAL;
    float value = (float)m->value;
    if (!isfinite(value)) /* finite as a double, too large for a float: saturate */
        value = m->value > 0 ? 3.40282347e38f : -3.40282347e38f;
    proto__write_header(&w, MSG_EVENT);
    proto_write_varint(&w, m->seq);
    proto_write_varint(&w, m->tick);
    proto__write_u8(&w, m->type);
    proto_write_string(&w, m->a, EVENT_STR_MAX);
    proto_write_string(&w, m->b, EVENT_STR_MAX);
    proto_write_svarint(&w, mm_of(m->point.x));
    proto_write_svarint(&w, mm_of(m->point.y));
    proto_write_svarint(&w, mm_of(m->point.z));
    proto__write_f32(&w, value);
    return proto__writer_result(&w);
}

static double read_mm(proto_reader *r)
{
    int64_t v = proto_read_svarint(r);
    if (v < INT32_MIN || v > INT32_MAX) {
        proto__reader_fail(r, PROTO_ERANGE);
        return 0.0;
    }
    return (double)v / 1000.0;
}

int proto_decode_event(const uint8_t *buf, size_t len, msg_event *m)
{
    proto_reader r;
    if (!m)
        return PROTO_EINVAL;
    memset(m, 0, sizeof *m);
    int rc = proto__read_header(&r, buf, len, MSG_EVENT);
    if (rc)
        return rc;
    m->seq = proto__read_varint_max(&r, UINT32_MAX);
    m->tick = proto__read_varint_max(&r, UINT32_MAX);
    m->type = proto__read_u8(&r);
    if (!r.error && !event_type_ok(m->type))
        proto__reader_fail(&r, PROTO_ERANGE);
    proto_read_string(&r, m->a, sizeof m->a, EVENT_STR_MAX);
    proto_read_string(&r, m->b, sizeof m->b, EVENT_STR_MAX);
    m->point.x = read_mm(&r);
    m->point.y = read_mm(&r);
    m->point.z = read_mm(&r);
    float v = proto__read_f32(&r);
    if (!r.error && !isfinite(v))
        proto__reader_fail(&r, PROTO_ERANGE);
    m->value = v;
    return reader_done(&r);
}

/* ---------------------------------------------------------------------------------------- */

static int signal_ok(const msg_signal *m)
{
    return m->signal < SIG__COUNT && m->move_slowly <= 1 && m->addressed <= 1 &&
           (m->addressed ? m->crane < SIM_MAX_CRANES : m->crane == 0);
}

int proto_encode_signal(uint8_t *buf, size_t cap, const msg_signal *m)
{
    proto_writer w;
    int rc = writer_open(&w, buf, cap, m);
    if (rc)
        return rc;
    if (!signal_ok(m))
        return PROTO_EINVAL;
    proto__write_header(&w, MSG_SIGNAL);
    proto__write_u8(&w, m->signal);
    proto__write_u8(&w, m->move_slowly);
    if (m->addressed)
        proto__write_u8(&w, m->crane);
    return proto__writer_result(&w);
}

int proto_decode_signal(const uint8_t *buf, size_t len, msg_signal *m)
{
    proto_reader r;
    if (!m)
        return PROTO_EINVAL;
    memset(m, 0, sizeof *m);
    int rc = proto__read_header(&r, buf, len, MSG_SIGNAL);
    if (rc)
        return rc;
    m->signal = proto__read_u8(&r);
    m->move_slowly = proto__read_u8(&r);
    /* The address is optional: a signal without it is to every crane. */
    if (!r.error && len == 5) {
        m->addressed = 1;
        m->crane = proto__read_u8(&r);
    }
    if (!r.error && !signal_ok(m))
        proto__reader_fail(&r, PROTO_ERANGE);
    return reader_done(&r);
}

/* ---------------------------------------------------------------------------------------- */

static int wind_ok(const float *wd)
{
    for (int i = 0; i < 4; i++)
        if (!isfinite(wd[i]))
            return 0;
    return wd[0] >= 0.0f && wd[0] <= MAX_WIND_MPS && wd[2] >= 0.0f && wd[2] <= MAX_WIND_MPS &&
           wd[3] >= 0.0f;
}

/* A library file name: 1..PROTO_FILE_LEN printable ASCII bytes, no '/' or '\\', not "."
 * or "..": it names a file in the library and nothing outside it. */
static int file_name_ok(const char *f)
{
    size_t n = strlen(f);
    if (n == 0 || n > PROTO_FILE_LEN || strcmp(f, ".") == 0 || strcmp(f, "..") == 0)
        return 0;
    for (size_t i = 0; i < n; i++)
        if ((unsigned char)f[i] < 0x21 || (unsigned char)f[i] > 0x7e || f[i] == '/' || f[i] == '\\')
            return 0;
    return 1;
}

static int gust_ok(const msg_instructor *m)
{
    for (int i = 0; i < 3; i++)
        if (!isfinite(m->gust[i]))
            return 0;
    if (m->gust_kind == PROTO_GUST_TURBULENCE)
        return m->gust[0] >= 0 && m->gust[0] <= 30 &&
               (m->gust[1] == 0 || (m->gust[1] >= 1 && m->gust[1] <= 10000)) && m->gust[2] == 0 &&
               m->arg <= UINT32_MAX;
    if (m->gust_kind == PROTO_GUST_DISCRETE)
        return m->gust[0] >= -100 && m->gust[0] <= 100 && m->gust[1] >= 0 && m->gust[1] <= 3600 &&
               m->gust[2] >= 0 && m->gust[2] <= 3600 && m->arg == 0;
    return 0;
}

static int instructor_ok(const msg_instructor *m)
{
    if (m->cmd < ICMD_PAUSE || m->cmd > ICMD_END_SESSION || m->cmd == 19)
        return 0;
    if (m->cmd == ICMD_OPEN_SESSION && !file_name_ok(m->scenario))
        return 0;
    if (m->cmd == ICMD_SET_GUST && !gust_ok(m))
        return 0;
    if (m->cmd == ICMD_FAULT && m->fault == FAULT_LMI_DRIFT &&
        !(m->value >= -90.0f && m->value <= 900.0f))
        return 0;
    if (m->cmd == ICMD_SPEED && !(m->speed >= PROTO_SPEED_MIN && m->speed <= PROTO_SPEED_MAX))
        return 0;
    if ((m->cmd == ICMD_NEXT_EVENT || m->cmd == ICMD_PREV_EVENT) &&
        m->event_type != PROTO_ANY_EVENT && !event_type_ok(m->event_type))
        return 0;
    if ((m->cmd == ICMD_SEEK || m->cmd == ICMD_OPEN_RECORDING) && m->arg > PROTO_MAX_STEP)
        return 0;
    if (m->cmd == ICMD_SET_WIND && !wind_ok(m->wind))
        return 0;
    if (m->cmd == ICMD_FAULT && (m->fault < FAULT_HOIST_BRAKE || m->fault > FAULT_SLEW_BRAKE ||
                                 !crane_ok(m->crane) || m->announced > 1))
        return 0;
    return 1;
}

int proto_encode_instructor(uint8_t *buf, size_t cap, const msg_instructor *m)
{
    proto_writer w;
    int rc = writer_open(&w, buf, cap, m);
    if (rc)
        return rc;
    if (!instructor_ok(m))
        return PROTO_EINVAL;
    proto__write_header(&w, MSG_INSTRUCTOR);
    proto__write_u8(&w, m->cmd);
    proto_write_varint(&w, m->session_id);
    if (m->cmd == ICMD_SET_WIND)
        for (int i = 0; i < 4; i++)
            proto__write_f32(&w, m->wind[i]);
    if (m->cmd == ICMD_FAULT) {
        proto__write_u8(&w, (uint8_t)(m->fault | (m->announced ? PROTO_FAULT_ANNOUNCED : 0u)));
        proto__write_u8(&w, (uint8_t)m->crane);
        if (m->fault == FAULT_LMI_DRIFT)
            proto__write_f32(&w, m->value);
    }
    if (m->cmd == ICMD_SEEK || m->cmd == ICMD_OPEN_RECORDING)
        proto_write_varint(&w, m->arg);
    if (m->cmd == ICMD_OPEN_SESSION)
        proto_write_string(&w, m->scenario, PROTO_FILE_LEN);
    if (m->cmd == ICMD_SET_GUST) {
        proto__write_u8(&w, m->gust_kind);
        for (int i = 0; i < 3; i++)
            proto__write_f32(&w, m->gust[i]);
        proto_write_varint(&w, m->arg);
    }
    if (m->cmd == ICMD_SPEED)
        proto__write_f32(&w, m->speed);
    if (m->cmd == ICMD_NEXT_EVENT || m->cmd == ICMD_PREV_EVENT)
        proto__write_u8(&w, m->event_type);
    return proto__writer_result(&w);
}

int proto_decode_instructor(const uint8_t *buf, size_t len, msg_instructor *m)
{
    proto_reader r;
    if (!m)
        return PROTO_EINVAL;
    memset(m, 0, sizeof *m);
    m->crane = -1;
    int rc = proto__read_header(&r, buf, len, MSG_INSTRUCTOR);
    if (rc)
        return rc;
    m->cmd = proto__read_u8(&r);
    m->session_id = proto__read_varint_max(&r, UINT32_MAX);
    if (m->cmd == ICMD_SET_WIND)
        for (int i = 0; i < 4; i++)
            m->wind[i] = proto__read_f32(&r);
    if (m->cmd == ICMD_FAULT) {
        uint8_t f = proto__read_u8(&r);
        m->fault = (uint8_t)(f & ~PROTO_FAULT_ANNOUNCED);
        m->announced = (f & PROTO_FAULT_ANNOUNCED) ? 1 : 0;
        m->crane = (int8_t)proto__read_u8(&r);
        if (m->fault == FAULT_LMI_DRIFT)
            m->value = proto__read_f32(&r);
    }
    if (m->cmd == ICMD_SEEK || m->cmd == ICMD_OPEN_RECORDING)
        m->arg = proto_read_varint(&r);
    if (m->cmd == ICMD_OPEN_SESSION)
        proto_read_string(&r, m->scenario, sizeof m->scenario, PROTO_FILE_LEN);
    if (m->cmd == ICMD_SET_GUST) {
        m->gust_kind = proto__read_u8(&r);
        for (int i = 0; i < 3; i++)
            m->gust[i] = proto__read_f32(&r);
        m->arg = proto_read_varint(&r);
    }
    if (m->cmd == ICMD_SPEED)
        m->speed = proto__read_f32(&r);
    if (m->cmd == ICMD_NEXT_EVENT || m->cmd == ICMD_PREV_EVENT)
        m->event_type = proto__read_u8(&r);
    if (!r.error && !instructor_ok(m))
        proto__reader_fail(&r, PROTO_ERANGE);
    return reader_done(&r);
}

int proto_encode_list_request(uint8_t *buf, size_t cap)
{
    proto_writer w;
    if (!buf)
        return PROTO_EINVAL;
    proto_writer_init(&w, buf, cap);
    proto__write_header(&w, MSG_LIST_REQUEST);
    return proto__writer_result(&w);
}

int proto_decode_list_request(const uint8_t *buf, size_t len)
{
    proto_reader r;
    int rc = proto__read_header(&r, buf, len, MSG_LIST_REQUEST);
    if (rc)
        return rc;
    return reader_done(&r);
}

/* ---------------------------------------------------------------------------------------- */

int proto_encode_session_list(uint8_t *buf, size_t cap, const msg_session_list *m)
{
    proto_writer w;
    int rc = writer_open(&w, buf, cap, m);
    if (rc)
        return rc;
    if (m->n > PROTO_MAX_SESSIONS_LISTED)
        return PROTO_EINVAL;
    for (int i = 0; i < m->n; i++)
        if (m->s[i].paused > 1)
            return PROTO_EINVAL;
    proto__write_header(&w, MSG_SESSION_LIST);
    proto__write_u8(&w, m->n);
    for (int i = 0; i < m->n; i++) {
        proto_write_varint(&w, m->s[i].session_id);
        proto_write_string(&w, m->s[i].scenario, SIM_NAME_LEN - 1);
        proto__write_u8(&w, m->s[i].clients);
        proto_write_varint(&w, m->s[i].tick);
        proto__write_u8(&w, m->s[i].paused);
    }
    return proto__writer_result(&w);
}

int proto_decode_session_list(const uint8_t *buf, size_t len, msg_session_list *m)
{
    proto_reader r;
    if (!m)
        return PROTO_EINVAL;
    memset(m, 0, sizeof *m);
    int rc = proto__read_header(&r, buf, len, MSG_SESSION_LIST);
    if (rc)
        return rc;
    m->n = proto__read_u8(&r);
    if (!r.error && m->n > PROTO_MAX_SESSIONS_LISTED)
        proto__reader_fail(&r, PROTO_ERANGE);
    for (int i = 0; i < m->n && !r.error; i++) {
        m->s[i].session_id = proto__read_varint_max(&r, UINT32_MAX);
        proto_read_string(&r, m->s[i].scenario, sizeof m->s[i].scenario, SIM_NAME_LEN - 1);
        m->s[i].clients = proto__read_u8(&r);
        m->s[i].tick = proto__read_varint_max(&r, UINT32_MAX);
        m->s[i].paused = proto__read_u8(&r);
        if (!r.error && m->s[i].paused > 1)
            proto__reader_fail(&r, PROTO_ERANGE);
    }
    return reader_done(&r);
}

int proto_encode_roster(uint8_t *buf, size_t cap, const msg_roster *m)
{
    proto_writer w;
    int rc = writer_open(&w, buf, cap, m);
    if (rc)
        return rc;
    if (m->n > PROTO_MAX_ROSTER)
        return PROTO_EINVAL;
    for (int i = 0; i < m->n; i++)
        if (!role_ok(m->c[i].role) || !crane_ok(m->c[i].crane))
            return PROTO_EINVAL;
    proto__write_header(&w, MSG_ROSTER);
    proto__write_u8(&w, m->n);
    for (int i = 0; i < m->n; i++) {
        proto_write_varint(&w, m->c[i].client_id);
        proto__write_u8(&w, m->c[i].role);
        proto__write_u8(&w, (uint8_t)m->c[i].crane);
        proto_write_string(&w, m->c[i].name, PROTO_NAME_LEN);
        proto__write_u16(&w, m->c[i].rtt_ms);
    }
    return proto__writer_result(&w);
}

int proto_decode_roster(const uint8_t *buf, size_t len, msg_roster *m)
{
    proto_reader r;
    if (!m)
        return PROTO_EINVAL;
    memset(m, 0, sizeof *m);
    int rc = proto__read_header(&r, buf, len, MSG_ROSTER);
    if (rc)
        return rc;
    m->n = proto__read_u8(&r);
    if (!r.error && m->n > PROTO_MAX_ROSTER)
        proto__reader_fail(&r, PROTO_ERANGE);
    for (int i = 0; i < m->n && !r.error; i++) {
        m->c[i].client_id = proto__read_varint_max(&r, UINT32_MAX);
        m->c[i].role = proto__read_u8(&r);
        m->c[i].crane = (int8_t)proto__read_u8(&r);
        if (!r.error && (!role_ok(m->c[i].role) || !crane_ok(m->c[i].crane)))
            proto__reader_fail(&r, PROTO_ERANGE);
        proto_read_string(&r, m->c[i].name, sizeof m->c[i].name, PROTO_NAME_LEN);
        m->c[i].rtt_ms = proto__read_u16(&r);
    }
    return reader_done(&r);
}

/* ---------------------------------------------------------------------------------------- */

static int replay_status_ok(const msg_replay_status *m)
{
    return m->first_step <= m->step && m->step <= m->last_step && m->last_step <= PROTO_MAX_STEP &&
           m->dt > 0 && isfinite(m->dt) && m->speed >= PROTO_SPEED_MIN &&
           m->speed <= PROTO_SPEED_MAX && m->playing <= 1;
}

int proto_encode_replay_status(uint8_t *buf, size_t cap, const msg_replay_status *m)
{
    proto_writer w;
    int rc = writer_open(&w, buf, cap, m);
    if (rc)
        return rc;
    if (!replay_status_ok(m))
        return PROTO_EINVAL;
    proto__write_header(&w, MSG_REPLAY_STATUS);
    proto_write_varint(&w, m->step);
    proto_write_varint(&w, m->first_step);
    proto_write_varint(&w, m->last_step);
    proto__write_f64(&w, m->dt);
    proto__write_f32(&w, m->speed);
    proto__write_u8(&w, m->playing);
    proto_write_varint(&w, m->divergences);
    proto_write_varint(&w, m->recording_id);
    return proto__writer_result(&w);
}

int proto_decode_replay_status(const uint8_t *buf, size_t len, msg_replay_status *m)
{
    proto_reader r;
    if (!m)
        return PROTO_EINVAL;
    memset(m, 0, sizeof *m);
    int rc = proto__read_header(&r, buf, len, MSG_REPLAY_STATUS);
    if (rc)
        return rc;
    m->step = proto_read_varint(&r);
    m->first_step = proto_read_varint(&r);
    m->last_step = proto_read_varint(&r);
    m->dt = proto__read_f64(&r);
    m->speed = proto__read_f32(&r);
    m->playing = proto__read_u8(&r);
    m->divergences = proto__read_varint_max(&r, UINT32_MAX);
    m->recording_id = proto__read_varint_max(&r, UINT32_MAX);
    if (!r.error && !replay_status_ok(m))
        proto__reader_fail(&r, PROTO_ERANGE);
    return reader_done(&r);
}

/* A recorded step written as the gap from the previous one (REPLAY_MARKS, REPLAY_DEDUCTIONS):
 * *step moves on by the gap read, which may not take it past PROTO_MAX_STEP. */
static uint64_t read_step(proto_reader *r, uint64_t *step)
{
    uint64_t gap = proto_read_varint(r);
    if (!r->error && gap > PROTO_MAX_STEP - *step)
        proto__reader_fail(r, PROTO_ERANGE);
    else
        *step += gap;
    return *step;
}

int proto_encode_replay_marks(uint8_t *buf, size_t cap, const msg_replay_marks *m)
{
    proto_writer w;
    int rc = writer_open(&w, buf, cap, m);
    if (rc)
        return rc;
    if (m->n > PROTO_MAX_MARKS)
        return PROTO_EINVAL;
    uint64_t prev = 0;
    for (int i = 0; i < m->n; i++) {
        if (m->m[i].step < prev || m->m[i].step > PROTO_MAX_STEP || !event_type_ok(m->m[i].type))
            return PROTO_EINVAL;
        prev = m->m[i].step;
    }
    proto__write_header(&w, MSG_REPLAY_MARKS);
    proto_write_varint(&w, m->n);
    prev = 0;
    for (int i = 0; i < m->n; i++) {
        proto_write_varint(&w, m->m[i].step - prev);
        proto__write_u8(&w, m->m[i].type);
        prev = m->m[i].step;
    }
    return proto__writer_result(&w);
}

int proto_decode_replay_marks(const uint8_t *buf, size_t len, msg_replay_marks *m)
{
    proto_reader r;
    if (!m)
        return PROTO_EINVAL;
    memset(m, 0, sizeof *m);
    int rc = proto__read_header(&r, buf, len, MSG_REPLAY_MARKS);
    if (rc)
        return rc;
    m->n = (uint16_t)proto__read_varint_max(&r, PROTO_MAX_MARKS);
    uint64_t step = 0;
    for (int i = 0; i < m->n && !r.error; i++) {
        m->m[i].step = read_step(&r, &step);
        m->m[i].type = proto__read_u8(&r);
        if (!r.error && !event_type_ok(m->m[i].type))
            proto__reader_fail(&r, PROTO_ERANGE);
    }
    return reader_done(&r);
}

static int points_ok(float p)
{
    return isfinite(p) && p >= 0.0f;
}

int proto_encode_replay_deductions(uint8_t *buf, size_t cap, const msg_replay_deductions *m)
{
    proto_writer w;
    int rc = writer_open(&w, buf, cap, m);
    if (rc)
        return rc;
    if (m->n > PROTO_MAX_DEDUCTIONS)
        return PROTO_EINVAL;
    uint64_t prev = 0;
    for (int i = 0; i < m->n; i++) {
        if (m->d[i].step < prev || m->d[i].step > PROTO_MAX_STEP || !points_ok(m->d[i].points))
            return PROTO_EINVAL;
        prev = m->d[i].step;
    }
    proto__write_header(&w, MSG_REPLAY_DEDUCTIONS);
    proto_write_varint(&w, m->n);
    prev = 0;
    for (int i = 0; i < m->n; i++) {
        proto_write_varint(&w, m->d[i].step - prev);
        proto__write_f32(&w, m->d[i].points);
        proto_write_string(&w, m->d[i].rule, PROTO_DEDUCTION_STR_MAX);
        proto_write_string(&w, m->d[i].text, PROTO_DEDUCTION_STR_MAX);
        prev = m->d[i].step;
    }
    return proto__writer_result(&w);
}

int proto_decode_replay_deductions(const uint8_t *buf, size_t len, msg_replay_deductions *m)
{
    proto_reader r;
    if (!m)
        return PROTO_EINVAL;
    memset(m, 0, sizeof *m);
    int rc = proto__read_header(&r, buf, len, MSG_REPLAY_DEDUCTIONS);
    if (rc)
        return rc;
    m->n = (uint16_t)proto__read_varint_max(&r, PROTO_MAX_DEDUCTIONS);
    uint64_t step = 0;
    for (int i = 0; i < m->n && !r.error; i++) {
        m->d[i].step = read_step(&r, &step);
        m->d[i].points = proto__read_f32(&r);
        if (!r.error && !points_ok(m->d[i].points))
            proto__reader_fail(&r, PROTO_ERANGE);
        proto_read_string(&r, m->d[i].rule, sizeof m->d[i].rule, PROTO_DEDUCTION_STR_MAX);
        proto_read_string(&r, m->d[i].text, sizeof m->d[i].text, PROTO_DEDUCTION_STR_MAX);
    }
    if (r.error)
        m->n = 0; /* nothing half-read is left for a caller that ignores the error */
    return reader_done(&r);
}

int proto_encode_recording_list(uint8_t *buf, size_t cap, const msg_recording_list *m)
{
    proto_writer w;
    int rc = writer_open(&w, buf, cap, m);
    if (rc)
        return rc;
    if (m->n > PROTO_MAX_RECORDINGS_LISTED)
        return PROTO_EINVAL;
    for (int i = 0; i < m->n; i++)
        if (m->r[i].result > 3 || !(m->r[i].duration_s >= 0) || !isfinite(m->r[i].duration_s))
            return PROTO_EINVAL;
    proto__write_header(&w, MSG_RECORDING_LIST);
    proto__write_u8(&w, m->n);
    for (int i = 0; i < m->n; i++) {
        proto_write_varint(&w, m->r[i].id);
        proto_write_string(&w, m->r[i].scenario, SIM_NAME_LEN - 1);
        proto_write_varint(&w, m->r[i].start_unix_s);
        proto__write_f32(&w, m->r[i].duration_s);
        proto__write_u8(&w, m->r[i].result);
    }
    return proto__writer_result(&w);
}

int proto_decode_recording_list(const uint8_t *buf, size_t len, msg_recording_list *m)
{
    proto_reader r;
    if (!m)
        return PROTO_EINVAL;
    memset(m, 0, sizeof *m);
    int rc = proto__read_header(&r, buf, len, MSG_RECORDING_LIST);
    if (rc)
        return rc;
    m->n = proto__read_u8(&r);
    if (!r.error && m->n > PROTO_MAX_RECORDINGS_LISTED)
        proto__reader_fail(&r, PROTO_ERANGE);
    for (int i = 0; i < m->n && !r.error; i++) {
        m->r[i].id = proto__read_varint_max(&r, UINT32_MAX);
        proto_read_string(&r, m->r[i].scenario, sizeof m->r[i].scenario, SIM_NAME_LEN - 1);
        m->r[i].start_unix_s = proto_read_varint(&r);
        m->r[i].duration_s = proto__read_f32(&r);
        m->r[i].result = proto__read_u8(&r);
        if (!r.error && (m->r[i].result > 3 || !(m->r[i].duration_s >= 0) ||
                         !isfinite(m->r[i].duration_s)))
            proto__reader_fail(&r, PROTO_ERANGE);
    }
    return reader_done(&r);
}

/* ---------------------------------------------------------------------------------------- */

static int text_ok(const char *t, size_t max)
{
    return strlen(t) <= max;
}

int proto_encode_scenario_list(uint8_t *buf, size_t cap, const msg_scenario_list *m)
{
    proto_writer w;
    int rc = writer_open(&w, buf, cap, m);
    if (rc)
        return rc;
    if (m->n > PROTO_MAX_SCENARIOS_LISTED)
        return PROTO_EINVAL;
    for (int i = 0; i < m->n; i++)
        if (!file_name_ok(m->e[i].file) || m->e[i].n_cranes > SIM_MAX_CRANES)
            return PROTO_EINVAL;
    proto__write_header(&w, MSG_SCENARIO_LIST);
    proto__write_u8(&w, m->n);
    for (int i = 0; i < m->n; i++) {
        proto_write_string(&w, m->e[i].file, PROTO_FILE_LEN);
        proto_write_string(&w, m->e[i].name, SIM_NAME_LEN - 1);
        proto__write_u8(&w, m->e[i].n_cranes);
    }
    return proto__writer_result(&w);
}

int proto_decode_scenario_list(const uint8_t *buf, size_t len, msg_scenario_list *m)
{
    proto_reader r;
    if (!m)
        return PROTO_EINVAL;
    memset(m, 0, sizeof *m);
    int rc = proto__read_header(&r, buf, len, MSG_SCENARIO_LIST);
    if (rc)
        return rc;
    m->n = proto__read_u8(&r);
    if (!r.error && m->n > PROTO_MAX_SCENARIOS_LISTED)
        proto__reader_fail(&r, PROTO_ERANGE);
    for (int i = 0; i < m->n && !r.error; i++) {
        proto_read_string(&r, m->e[i].file, sizeof m->e[i].file, PROTO_FILE_LEN);
        proto_read_string(&r, m->e[i].name, sizeof m->e[i].name, SIM_NAME_LEN - 1);
        m->e[i].n_cranes = proto__read_u8(&r);
        if (!r.error && (!file_name_ok(m->e[i].file) || m->e[i].n_cranes > SIM_MAX_CRANES))
            proto__reader_fail(&r, PROTO_ERANGE);
    }
    return reader_done(&r);
}

static int session_info_ok(const msg_session_info *m)
{
    if (m->state > PROTO_SESSION_ENDED || m->replay > 1 || m->n_seats > PROTO_MAX_SEATS_LISTED ||
        m->n_holders > PROTO_MAX_HOLDERS)
        return 0;
    for (int i = 0; i < m->n_seats; i++)
        if (m->seat[i].role < ROLE_OPERATOR || m->seat[i].role > ROLE_OBSERVER)
            return 0;
    for (int i = 0; i < m->n_holders; i++)
        if (m->holder[i].seat >= m->n_seats)
            return 0;
    return 1;
}

int proto_encode_session_info(uint8_t *buf, size_t cap, const msg_session_info *m)
{
    proto_writer w;
    int rc = writer_open(&w, buf, cap, m);
    if (rc)
        return rc;
    if (!session_info_ok(m))
        return PROTO_EINVAL;
    for (int i = 0; i < m->n_seats; i++)
        if (!text_ok(m->seat[i].crane, SIM_ID_LEN - 1) || !text_ok(m->seat[i].code, PROTO_CODE_LEN))
            return PROTO_EINVAL;
    proto__write_header(&w, MSG_SESSION_INFO);
    proto_write_varint(&w, m->session_id);
    proto_write_string(&w, m->scenario, SIM_NAME_LEN - 1);
    proto__write_u8(&w, m->state);
    proto__write_u8(&w, m->replay);
    proto_write_varint(&w, m->tick);
    proto__write_u8(&w, m->n_seats);
    for (int i = 0; i < m->n_seats; i++) {
        proto__write_u8(&w, m->seat[i].role);
        proto_write_string(&w, m->seat[i].crane, SIM_ID_LEN - 1);
        proto_write_string(&w, m->seat[i].code, PROTO_CODE_LEN);
        proto__write_u8(&w, m->seat[i].capacity);
    }
    proto__write_u8(&w, m->n_holders);
    for (int i = 0; i < m->n_holders; i++) {
        proto__write_u8(&w, m->holder[i].seat);
        proto_write_string(&w, m->holder[i].name, PROTO_NAME_LEN);
    }
    return proto__writer_result(&w);
}

int proto_decode_session_info(const uint8_t *buf, size_t len, msg_session_info *m)
{
    proto_reader r;
    if (!m)
        return PROTO_EINVAL;
    memset(m, 0, sizeof *m);
    int rc = proto__read_header(&r, buf, len, MSG_SESSION_INFO);
    if (rc)
        return rc;
    m->session_id = proto__read_varint_max(&r, UINT32_MAX);
    proto_read_string(&r, m->scenario, sizeof m->scenario, SIM_NAME_LEN - 1);
    m->state = proto__read_u8(&r);
    m->replay = proto__read_u8(&r);
    m->tick = proto__read_varint_max(&r, UINT32_MAX);
    m->n_seats = proto__read_u8(&r);
    if (!r.error && m->n_seats > PROTO_MAX_SEATS_LISTED)
        proto__reader_fail(&r, PROTO_ERANGE);
    for (int i = 0; i < m->n_seats && !r.error; i++) {
        m->seat[i].role = proto__read_u8(&r);
        proto_read_string(&r, m->seat[i].crane, sizeof m->seat[i].crane, SIM_ID_LEN - 1);
        proto_read_string(&r, m->seat[i].code, sizeof m->seat[i].code, PROTO_CODE_LEN);
        m->seat[i].capacity = proto__read_u8(&r);
    }
    m->n_holders = proto__read_u8(&r);
    if (!r.error && m->n_holders > PROTO_MAX_HOLDERS)
        proto__reader_fail(&r, PROTO_ERANGE);
    for (int i = 0; i < m->n_holders && !r.error; i++) {
        m->holder[i].seat = proto__read_u8(&r);
        proto_read_string(&r, m->holder[i].name, sizeof m->holder[i].name, PROTO_NAME_LEN);
    }
    if (!r.error && !session_info_ok(m))
        proto__reader_fail(&r, PROTO_ERANGE);
    return reader_done(&r);
}

/* ---------------------------------------------------------------------------------------- */

static int fault_of_name(const char *name)
{
    static const struct {
        const char *name;
        int code;
    } f[] = {{"hoist_brake", FAULT_HOIST_BRAKE}, {"slew_jam", FAULT_SLEW_JAM},
             {"lmi_fail", FAULT_LMI_FAIL},       {"clear", FAULT_CLEAR},
             {"lmi_drift", FAULT_LMI_DRIFT},     {"signal_drop", FAULT_SIGNAL_DROP},
             {"slew_brake", FAULT_SLEW_BRAKE}};
    for (size_t i = 0; i < sizeof f / sizeof f[0]; i++)
        if (strcmp(f[i].name, name) == 0)
            return f[i].code;
    return 0;
}

int proto_instructor_from_script(const script_cmd *c, uint32_t session_id, uint32_t last_opened,
                                 msg_instructor *m)
{
    memset(m, 0, sizeof *m);
    m->session_id = session_id;
    m->crane = -1;
    switch (c->kind) {
    case SCMD_WIND:
        m->cmd = ICMD_SET_WIND;
        for (int i = 0; i < 4; i++)
            m->wind[i] = (float)c->wind[i];
        return 1;
    case SCMD_TURBULENCE:
        m->cmd = ICMD_SET_GUST;
        m->gust_kind = PROTO_GUST_TURBULENCE;
        m->gust[0] = (float)c->wind[0];
        m->gust[1] = (float)c->wind[1];
        m->arg = (uint64_t)c->wind[2];
        return 1;
    case SCMD_GUST:
        m->cmd = ICMD_SET_GUST;
        m->gust_kind = PROTO_GUST_DISCRETE;
        for (int i = 0; i < 3; i++)
            m->gust[i] = (float)c->wind[i];
        return 1;
    case SCMD_FAULT:
        m->cmd = ICMD_FAULT;
        m->fault = (uint8_t)fault_of_name(c->word);
        m->crane = (int8_t)c->crane;
        m->value = (float)c->value;
        m->announced = c->on ? 1 : 0;
        return 1;
    case SCMD_PAUSE:
        m->cmd = ICMD_PAUSE;
        return 1;
    case SCMD_RESUME:
        m->cmd = ICMD_RESUME;
        return 1;
    case SCMD_RESET:
        m->cmd = ICMD_RESET;
        return 1;
    case SCMD_OPEN:
        m->cmd = ICMD_OPEN_SESSION;
        strncpy(m->scenario, c->word, sizeof m->scenario - 1); /* word is shorter */
        return 1;
    case SCMD_END_SESSION:
        m->cmd = ICMD_END_SESSION;
        m->session_id = c->value > 0 ? (uint32_t)c->value : last_opened;
        return 1;
    default:
        return 0;
    }
}
