/*
 * epac_pil_link.c - PIL link framing and payloads (epac_pil_link.h).
 */
#include <string.h>
#include "epac_pil_link.h"
#include "epac/epac_le.h"
#include "epac/epac_param_record.h"
#include "epac/epac_pstore.h"
#include "epac/epac_status_fields.h"

/* a SETUP carries the force limit and a record of every parameter; a STORE
 * a stored record of up to EPAC_PSTORE_MAX_ENTRIES entries and a state byte */
_Static_assert(EPAC_PIL_MAX_PAYLOAD >= 4u + EPAC_PARAM_RECORD_MAX_BYTES,
               "a SETUP must fit one frame");
_Static_assert(EPAC_PIL_MAX_PAYLOAD >= 1u + EPAC_PIL_RECORD_MIN + 8u * EPAC_PSTORE_MAX_ENTRIES,
               "a STORE of the largest record must fit one frame");
_Static_assert(EPAC_PIL_MAX_PAYLOAD <= 0xFFFFu, "the length is a u16");

uint16_t epac_pil_crc16(uint16_t crc, const uint8_t *p, size_t len)
{
    for (size_t i = 0; i < len; i++) {
        crc ^= (uint16_t)((uint16_t)p[i] << 8);
        for (int b = 0; b < 8; b++) {
            const uint32_t shifted = (uint32_t)crc << 1;
            crc = (uint16_t)(((crc & 0x8000u) != 0u) ? (shifted ^ 0x1021u) : shifted);
        }
    }
    return crc;
}

size_t epac_pil_frame(uint8_t *out, uint8_t type, const uint8_t *payload, size_t len)
{
    if (len > EPAC_PIL_MAX_PAYLOAD) {
        return 0u;
    }
    out[0] = EPAC_PIL_SOF;
    out[1] = type;
    epac_le_put_u16(&out[2], (uint16_t)len);     /* length, little-endian u16 */
    if (len > 0u) {
        memcpy(&out[EPAC_PIL_HEADER], payload, len);
    }
    const uint16_t crc = epac_pil_crc16(0xFFFFu, &out[1], len + (EPAC_PIL_HEADER - 1u));
    epac_le_put_u16(&out[EPAC_PIL_HEADER + len], crc);
    return len + EPAC_PIL_HEADER + 2u;
}

static size_t put_can(uint8_t *p, const epac_can_frame_t *f)
{
    epac_le_put_u32(p, f->id);
    p[4] = f->dlc;
    p[5] = f->flags;
    memcpy(&p[6], f->data, 8u);
    return EPAC_PIL_CAN_BYTES;
}

static bool get_can(const uint8_t *p, epac_can_frame_t *f)
{
    f->id = epac_le_get_u32(p);
    f->dlc = p[4];
    f->flags = p[5];
    memcpy(f->data, &p[6], 8u);
    return f->dlc <= 8u;
}

#define TICK_FIXED 20u
#define REPLY_FIXED 33u

size_t epac_pil_put_tick(uint8_t *p, const epac_pil_tick_t *t)
{
    epac_le_put_u32(&p[0], t->seq);
    epac_le_put_u32(&p[4], t->time_us);
    p[8] = t->enc_kind;
    p[9] = t->enc_status;
    epac_le_put_u32(&p[10], t->enc_value);
    p[14] = t->count_kind;
    epac_le_put_u32(&p[15], t->count);
    const uint8_t n = (t->n_rx > EPAC_PIL_MAX_CAN) ? (uint8_t)EPAC_PIL_MAX_CAN : t->n_rx;
    p[19] = n;
    size_t off = TICK_FIXED;
    for (uint8_t i = 0u; i < n; i++) {
        off += put_can(&p[off], &t->rx[i]);
    }
    return off;
}

bool epac_pil_get_tick(const uint8_t *p, size_t len, epac_pil_tick_t *t)
{
    if (len < TICK_FIXED) {
        return false;
    }
    t->seq = epac_le_get_u32(&p[0]);
    t->time_us = epac_le_get_u32(&p[4]);
    t->enc_kind = p[8];
    t->enc_status = p[9];
    t->enc_value = epac_le_get_u32(&p[10]);
    t->count_kind = p[14];
    t->count = epac_le_get_u32(&p[15]);
    t->n_rx = p[19];
    if (t->enc_kind > 1u || t->count_kind > 1u || t->n_rx > EPAC_PIL_MAX_CAN ||
        len != TICK_FIXED + (size_t)t->n_rx * EPAC_PIL_CAN_BYTES) {
        return false;
    }
    for (uint8_t i = 0u; i < t->n_rx; i++) {
        if (!get_can(&p[TICK_FIXED + (size_t)i * EPAC_PIL_CAN_BYTES], &t->rx[i])) {
            return false;
        }
    }
    return true;
}

size_t epac_pil_put_reply(uint8_t *p, const epac_pil_reply_t *r)
{
    epac_le_put_u32(&p[0], r->seq);
    p[4] = r->status;
    p[5] = r->state;
    p[6] = r->fault;
    p[7] = r->amp_enable;
    epac_le_put_f32(&p[8], r->u_n);
    epac_le_put_f32(&p[12], r->v_m_per_s);
    epac_le_put_f32(&p[16], r->zhat_m);
    epac_le_put_f32(&p[20], r->vhat_m_per_s);
    epac_le_put_f32(&p[24], r->alpha_hat);
    epac_le_put_u32(&p[28], r->exec_instr);
    const uint8_t n = (r->n_tx > EPAC_PIL_MAX_CAN) ? (uint8_t)EPAC_PIL_MAX_CAN : r->n_tx;
    p[32] = n;
    size_t off = REPLY_FIXED;
    for (uint8_t i = 0u; i < n; i++) {
        off += put_can(&p[off], &r->tx[i]);
    }
    return off;
}

bool epac_pil_get_reply(const uint8_t *p, size_t len, epac_pil_reply_t *r)
{
    if (len < REPLY_FIXED) {
        return false;
    }
    r->seq = epac_le_get_u32(&p[0]);
    r->status = p[4];
    r->state = p[5];
    r->fault = p[6];
    r->amp_enable = p[7];
    r->u_n = epac_le_get_f32(&p[8]);
    r->v_m_per_s = epac_le_get_f32(&p[12]);
    r->zhat_m = epac_le_get_f32(&p[16]);
    r->vhat_m_per_s = epac_le_get_f32(&p[20]);
    r->alpha_hat = epac_le_get_f32(&p[24]);
    r->exec_instr = epac_le_get_u32(&p[28]);
    r->n_tx = p[32];
    if (r->n_tx > EPAC_PIL_MAX_CAN || len != REPLY_FIXED + (size_t)r->n_tx * EPAC_PIL_CAN_BYTES) {
        return false;
    }
    for (uint8_t i = 0u; i < r->n_tx; i++) {
        if (!get_can(&p[REPLY_FIXED + (size_t)i * EPAC_PIL_CAN_BYTES], &r->tx[i])) {
            return false;
        }
    }
    return true;
}

/* ---- the status snapshot: a cursor over the payload ------------------------------------ */
typedef struct {
    uint8_t *w;
    const uint8_t *r;
    size_t off;
} cursor_t;

static void w8(cursor_t *c, uint32_t v)
{
    c->w[c->off++] = (uint8_t)v;
}
static void w32(cursor_t *c, uint32_t v)
{
    epac_le_put_u32(&c->w[c->off], v);
    c->off += 4u;
}
static void wf(cursor_t *c, float f)
{
    epac_le_put_f32(&c->w[c->off], f);
    c->off += 4u;
}
static uint8_t r8(cursor_t *c)
{
    return c->r[c->off++];
}
static uint32_t r32(cursor_t *c)
{
    const uint32_t v = epac_le_get_u32(&c->r[c->off]);
    c->off += 4u;
    return v;
}
static float rf(cursor_t *c)
{
    const float f = epac_le_get_f32(&c->r[c->off]);
    c->off += 4u;
    return f;
}

/* the snapshot in the order of epac_status_fields.h */
#define STATUS_PUT_U8(m, t, max) w8(&c, st->m);
#define STATUS_PUT_BOOL(m, t, max) w8(&c, st->m ? 1u : 0u);
#define STATUS_PUT_E8(m, t, max) w8(&c, (uint32_t)st->m);
#define STATUS_PUT_ID8(m, t, max) w8(&c, (uint32_t)st->m & 0xFFu);
#define STATUS_PUT_PAD8(m, t, max) w8(&c, 0u);
#define STATUS_PUT_U32(m, t, max) w32(&c, st->m);
#define STATUS_PUT_F32(m, t, max) wf(&c, st->m);
#define STATUS_PUT(kind, m, t, max, src, jo, jn) STATUS_PUT_##kind(m, t, max)

/* ... and back; an enum byte beyond its last value refuses the snapshot */
#define STATUS_GET_U8(m, t, max) st->m = r8(&c);
#define STATUS_GET_BOOL(m, t, max) st->m = (r8(&c) != 0u);
#define STATUS_GET_E8(m, t, max) \
    { const uint8_t v_ = r8(&c); ok = ok && v_ <= (uint8_t)(max); st->m = (t)v_; }
#define STATUS_GET_ID8(m, t, max) st->m = (t)r8(&c);
#define STATUS_GET_PAD8(m, t, max) c.off += 1u;
#define STATUS_GET_U32(m, t, max) st->m = r32(&c);
#define STATUS_GET_F32(m, t, max) st->m = rf(&c);
#define STATUS_GET(kind, m, t, max, src, jo, jn) STATUS_GET_##kind(m, t, max)


size_t epac_pil_put_status(uint8_t *p, const epac_drive_status_t *st)
{
    cursor_t c = {.w = p, .r = NULL, .off = 0u};
    EPAC_STATUS_FIELDS(STATUS_PUT)
    return c.off;
}

bool epac_pil_get_status(const uint8_t *p, size_t len, epac_drive_status_t *st)
{
    if (len != EPAC_PIL_STATUS_BYTES) {
        return false;
    }
    memset(st, 0, sizeof(*st));
    cursor_t c = {.w = NULL, .r = p, .off = 0u};
    bool ok = true;
    EPAC_STATUS_FIELDS(STATUS_GET)
    return ok && c.off == EPAC_PIL_STATUS_BYTES;
}

void epac_pil_rx_init(epac_pil_rx_t *rx)
{
    memset(rx, 0, sizeof(*rx));
}

/* The length of a parameter record: 16 + 8 n bytes. */
static bool record_len_ok(size_t n)
{
    return n >= EPAC_PIL_RECORD_MIN && (n - EPAC_PIL_RECORD_MIN) % 8u == 0u;
}

/* A header worth waiting for: a known type with a length its payload can
 * have.  Checked before the payload arrives, so a false 0xA5 in noise does
 * not swallow the frames behind it while "waiting" for a long payload. */
static bool header_ok(uint8_t type, size_t n)
{
    switch (type) {
    case EPAC_PIL_TICK:
        return n >= TICK_FIXED && (n - TICK_FIXED) % EPAC_PIL_CAN_BYTES == 0u &&
               (n - TICK_FIXED) / EPAC_PIL_CAN_BYTES <= EPAC_PIL_MAX_CAN;
    case EPAC_PIL_REPLY:
        return n >= REPLY_FIXED && (n - REPLY_FIXED) % EPAC_PIL_CAN_BYTES == 0u &&
               (n - REPLY_FIXED) / EPAC_PIL_CAN_BYTES <= EPAC_PIL_MAX_CAN;
    case EPAC_PIL_HELLO:  return n == 4u;
    case EPAC_PIL_QUIT:   return n == 0u;
    case EPAC_PIL_INJECT: return n == 1u;
    case EPAC_PIL_FAULT:  return n == 10u;
    case EPAC_PIL_NAK:    return n == 5u;
    case EPAC_PIL_STORE:  return n >= 1u;   /* a stored record as it is, damaged or not */
    case EPAC_PIL_SETUP:  return n >= 4u && record_len_ok(n - 4u);
    case EPAC_PIL_READY:  return n == 4u;
    case EPAC_PIL_STATUS: return n == 4u + EPAC_PIL_STATUS_BYTES;
    case EPAC_PIL_STORE_WRITE: return record_len_ok(n);
    case EPAC_PIL_STORE_ACK:   return n == 1u;
    case EPAC_PIL_SETTINGS_QUERY: return n == 0u;
    case EPAC_PIL_SETTINGS:    return record_len_ok(n);
    default:              return false;
    }
}

/* Drop buf[0 .. next SOF after 0) and count it. */
static void resync(epac_pil_rx_t *rx)
{
    size_t k = 1u;
    while (k < rx->have && rx->buf[k] != EPAC_PIL_SOF) {
        k++;
    }
    rx->resync_bytes += (uint32_t)k;
    memmove(rx->buf, &rx->buf[k], rx->have - k);
    rx->have -= k;
}

bool epac_pil_rx_push(epac_pil_rx_t *rx, uint8_t byte, uint8_t *type,
                      const uint8_t **payload, size_t *len)
{
    if (rx->have == 0u && byte != EPAC_PIL_SOF) {
        rx->resync_bytes++;
        return false;
    }
    rx->buf[rx->have++] = byte;
    for (;;) {
        if (rx->have < EPAC_PIL_HEADER) {
            return false;
        }
        const size_t n = epac_le_get_u16(&rx->buf[2]);
        /* beyond the largest payload it would not fit buf: a bad header */
        if (n > EPAC_PIL_MAX_PAYLOAD || !header_ok(rx->buf[1], n)) {
            rx->crc_errors++;
            resync(rx);
            continue;
        }
        if (rx->have < n + EPAC_PIL_HEADER + 2u) {
            return false;
        }
        const uint16_t want = epac_pil_crc16(0xFFFFu, &rx->buf[1], n + (EPAC_PIL_HEADER - 1u));
        const uint16_t got = epac_le_get_u16(&rx->buf[EPAC_PIL_HEADER + n]);
        if (want == got) {
            rx->have = 0u;
            rx->frames_ok++;
            *type = rx->buf[1];
            *payload = &rx->buf[EPAC_PIL_HEADER];
            *len = n;
            return true;
        }
        /* bad CRC: drop up to the next SOF in what was received and look
         * again (a whole frame may already be buffered behind it) */
        rx->crc_errors++;
        resync(rx);
    }
}
