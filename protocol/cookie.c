/*
 * cookie.c: the datagrams of the cookie handshake that comes before ENet's connect
 * (docs/protocol.md §2.1), and the one field of ENet's CONNECT command the server reads
 * before ENet does. They are plain UDP datagrams, not ENet packets, so they are parsed by
 * byte offsets here; nothing in protocol/ includes ENet. The cookie itself is the server's
 * keyed hash (server/sv_cookie.c): to these functions it is an opaque u32.
 */
#include "protocol_local.h"

#include <string.h>

static const uint8_t cookie_magic[4] = {0xff, 0xff, 'C', 'K'};

static int cookie_header(const uint8_t *buf, size_t len, size_t want, uint8_t kind)
{
    if (!buf)
        return PROTO_EINVAL;
    if (len < 4 || memcmp(buf, cookie_magic, 4) != 0)
        return PROTO_EMAGIC;
    if (len < want)
        return PROTO_ETRUNC;
    if (len > want)
        return PROTO_ETRAILING;
    if (buf[4] != kind || buf[5] != PROTO_COOKIE_VERSION)
        return PROTO_ETYPE;
    return 0;
}

int proto_is_cookie_datagram(const uint8_t *buf, size_t len)
{
    return buf && len >= 2 && buf[0] == 0xff && buf[1] == 0xff;
}

int proto_encode_cookie_request(uint8_t *buf, size_t cap)
{
    if (!buf)
        return PROTO_EINVAL;
    if (cap < PROTO_COOKIE_REQUEST_LEN)
        return PROTO_ENOSPACE;
    memset(buf, 0, PROTO_COOKIE_REQUEST_LEN);
    memcpy(buf, cookie_magic, 4);
    buf[4] = PROTO_COOKIE_REQUEST;
    buf[5] = PROTO_COOKIE_VERSION;
    return PROTO_COOKIE_REQUEST_LEN;
}

int proto_decode_cookie_request(const uint8_t *buf, size_t len)
{
    int rc = cookie_header(buf, len, PROTO_COOKIE_REQUEST_LEN, PROTO_COOKIE_REQUEST);
    if (rc)
        return rc;
    for (size_t i = 6; i < PROTO_COOKIE_REQUEST_LEN; i++)
        if (buf[i] != 0)
            return PROTO_ERANGE;
    return 0;
}

int proto_encode_cookie_reply(uint8_t *buf, size_t cap, uint32_t cookie)
{
    if (!buf)
        return PROTO_EINVAL;
    if (cap < PROTO_COOKIE_REPLY_LEN)
        return PROTO_ENOSPACE;
    memcpy(buf, cookie_magic, 4);
    buf[4] = PROTO_COOKIE_REPLY;
    buf[5] = PROTO_COOKIE_VERSION;
    buf[6] = buf[7] = 0;
    for (int i = 0; i < 4; i++)
        buf[8 + i] = (uint8_t)(cookie >> (8 * i));
    return PROTO_COOKIE_REPLY_LEN;
}

int proto_decode_cookie_reply(const uint8_t *buf, size_t len, uint32_t *cookie)
{
    int rc = cookie_header(buf, len, PROTO_COOKIE_REPLY_LEN, PROTO_COOKIE_REPLY);
    if (rc)
        return rc;
    if (!cookie)
        return PROTO_EINVAL;
    if (buf[6] != 0 || buf[7] != 0)
        return PROTO_ERANGE;
    *cookie = (uint32_t)buf[8] | (uint32_t)buf[9] << 8 | (uint32_t)buf[10] << 16 |
              (uint32_t)buf[11] << 24;
    return 0;
}

/* ENet 1.3's wire layout (big-endian), from its protocol.h: a header of peerID u16 (flags in
 * bits 15 (sent time) and 14 (compressed), session in bits 13-12, peer id 0xFFF = none),
 * sentTime u16 when bit 15 is set; then commands, each starting with command u8 (number in
 * the low 4 bits, CONNECT = 2), channelID u8, reliableSequenceNumber u16. CONNECT's body:
 * outgoingPeerID u16, incomingSessionID u8, outgoingSessionID u8, then ten u32 (mtu,
 * windowSize, channelCount, incomingBandwidth, outgoingBandwidth, packetThrottleInterval,
 * packetThrottleAcceleration, packetThrottleDeceleration, connectID, data): 48 bytes. */
#define ENET_NO_PEER 0x0fffu
#define ENET_FLAG_SENT_TIME 0x8000u
#define ENET_FLAG_COMPRESSED 0x4000u
#define ENET_CMD_CONNECT 2u
#define ENET_CONNECT_LEN 48u
#define ENET_CONNECT_CHANNELS 16u /* channelCount's offset in the command */
#define ENET_CONNECT_ID 40u       /* connectID's offset in the command */
#define ENET_CONNECT_DATA 44u     /* data's offset in the command */

static uint32_t be32(const uint8_t *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | (uint32_t)p[3];
}

int proto_enet_connect(const uint8_t *buf, size_t len, proto_enet_connect_info *out)
{
    if (!buf || len < 2)
        return PROTO_ETRUNC;
    unsigned peer = (unsigned)buf[0] << 8 | buf[1];
    if ((peer & ENET_NO_PEER) != ENET_NO_PEER)
        return 0; /* to a peer: ENet's business */
    if (peer & ENET_FLAG_COMPRESSED)
        return PROTO_ERANGE; /* neither end compresses; a compressed connect hides its data */
    size_t head = (peer & ENET_FLAG_SENT_TIME) ? 4 : 2;
    if (len < head + ENET_CONNECT_LEN)
        return PROTO_ETRUNC;
    if (len > head + ENET_CONNECT_LEN)
        return PROTO_ETRAILING; /* a connect travels alone */
    const uint8_t *c = buf + head;
    if ((c[0] & 0x0fu) != ENET_CMD_CONNECT)
        return PROTO_ETYPE;
    if (out) {
        out->data = be32(c + ENET_CONNECT_DATA);
        out->channels = be32(c + ENET_CONNECT_CHANNELS);
        out->connect_id = be32(c + ENET_CONNECT_ID);
    }
    return 1;
}
