/*
 * epac_pstore.c - the persistent parameter record (see epac_pstore.h).
 */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "epac/epac_config.h"
#include "epac/epac_le.h"
#include "epac/epac_pstore.h"

#define HEADER_BYTES 12u
#define ENTRY_BYTES 8u
#define CRC_BYTES 4u

/* CRC-32 four bits at a time: a 16-entry table (64 bytes of flash) instead
 * of the usual 256 entries (1 KiB); a record of 30 entries takes ~500 steps. */
static const uint32_t crc_nibble[16] = {
    0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu,
    0x76DC4190u, 0x6B6B51F4u, 0x4DB26158u, 0x5005713Cu,
    0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu,
    0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu,
};

uint32_t epac_crc32(uint32_t crc, const uint8_t *data, size_t len)
{
    EPAC_ASSERT(data != NULL || len == 0u);
    crc = ~crc;
    for (size_t i = 0; i < len; i++) {
        crc ^= data[i];
        crc = (crc >> 4) ^ crc_nibble[crc & 0xFu];
        crc = (crc >> 4) ^ crc_nibble[crc & 0xFu];
    }
    return ~crc;
}

size_t epac_pstore_record_size(size_t n)
{
    return HEADER_BYTES + ENTRY_BYTES * n + CRC_BYTES;
}

epac_status_t epac_pstore_put_entry(uint8_t *buf, size_t cap, size_t i,
                                    const epac_pstore_entry_t *e)
{
    EPAC_ASSERT(buf != NULL && e != NULL);
    if (i >= EPAC_PSTORE_MAX_ENTRIES || cap < epac_pstore_record_size(i + 1u)) {
        return EPAC_ERR_RANGE;
    }
    uint8_t *p = &buf[HEADER_BYTES + ENTRY_BYTES * i];
    epac_le_put_u16(&p[0], e->id);
    epac_le_put_u16(&p[2], 0u);
    epac_le_put_f32(&p[4], e->value);
    return EPAC_OK;
}

/* The value of entry i as stored. */
static float entry_value(const uint8_t *rec, size_t i)
{
    return epac_le_get_f32(&rec[HEADER_BYTES + ENTRY_BYTES * i + 4u]);
}

epac_status_t epac_pstore_seal(uint8_t *buf, size_t cap, uint32_t seq, size_t n, size_t *len)
{
    EPAC_ASSERT(buf != NULL && len != NULL);
    *len = 0u;
    if (n > EPAC_PSTORE_MAX_ENTRIES || cap < epac_pstore_record_size(n)) {
        return EPAC_ERR_RANGE;
    }
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(entry_value(buf, i))) {
            return EPAC_ERR_NOT_FINITE;
        }
    }
    epac_le_put_u32(&buf[0], EPAC_PSTORE_MAGIC);
    epac_le_put_u16(&buf[4], (uint16_t)EPAC_PSTORE_FORMAT);
    epac_le_put_u16(&buf[6], (uint16_t)n);
    epac_le_put_u32(&buf[8], seq);
    const size_t body = HEADER_BYTES + ENTRY_BYTES * n;
    epac_le_put_u32(&buf[body], epac_crc32(0u, buf, body));
    *len = body + CRC_BYTES;
    return EPAC_OK;
}

epac_status_t epac_pstore_encode(uint8_t *buf, size_t cap, uint32_t seq,
                                 const epac_pstore_entry_t *entries, size_t n,
                                 size_t *len)
{
    EPAC_ASSERT(buf != NULL && len != NULL && (entries != NULL || n == 0u));
    *len = 0u;
    if (n > EPAC_PSTORE_MAX_ENTRIES || cap < epac_pstore_record_size(n)) {
        return EPAC_ERR_RANGE;
    }
    for (size_t i = 0; i < n; i++) {
        (void)epac_pstore_put_entry(buf, cap, i, &entries[i]);   /* fits: checked above */
    }
    return epac_pstore_seal(buf, cap, seq, n, len);
}

epac_status_t epac_pstore_check(const uint8_t *buf, size_t len, uint32_t *seq, size_t *n,
                                size_t *used)
{
    EPAC_ASSERT(buf != NULL && seq != NULL && n != NULL && used != NULL);
    *n = 0u;
    *used = 0u;
    if (len < 4u || epac_le_get_u32(buf) == 0xFFFFFFFFu) {
        return EPAC_ERR_EMPTY;
    }
    if (len < epac_pstore_record_size(0u) || epac_le_get_u32(buf) != EPAC_PSTORE_MAGIC ||
        epac_le_get_u16(&buf[4]) != EPAC_PSTORE_FORMAT) {
        return EPAC_ERR_INPUT;
    }
    const size_t count = epac_le_get_u16(&buf[6]);
    const size_t size = epac_pstore_record_size(count);
    if (count > EPAC_PSTORE_MAX_ENTRIES || size > len) {
        return EPAC_ERR_INPUT;
    }
    const size_t body = size - CRC_BYTES;
    if (epac_crc32(0u, buf, body) != epac_le_get_u32(&buf[body])) {
        return EPAC_ERR_INPUT;
    }
    for (size_t i = 0; i < count; i++) {
        if (epac_le_get_u16(&buf[HEADER_BYTES + ENTRY_BYTES * i + 2u]) != 0u ||
            !isfinite(entry_value(buf, i))) {
            return EPAC_ERR_INPUT;
        }
    }
    *seq = epac_le_get_u32(&buf[8]);
    *n = count;
    *used = size;
    return EPAC_OK;
}

void epac_pstore_get_entry(const uint8_t *rec, size_t i, epac_pstore_entry_t *e)
{
    EPAC_ASSERT(rec != NULL && e != NULL && i < EPAC_PSTORE_MAX_ENTRIES);
    e->id = epac_le_get_u16(&rec[HEADER_BYTES + ENTRY_BYTES * i]);
    e->value = entry_value(rec, i);
}

epac_status_t epac_pstore_decode(const uint8_t *buf, size_t len, uint32_t *seq,
                                 epac_pstore_entry_t *entries, size_t cap,
                                 size_t *n, size_t *used)
{
    EPAC_ASSERT(buf != NULL && seq != NULL && n != NULL && used != NULL &&
                (entries != NULL || cap == 0u));
    size_t count = 0u;
    const epac_status_t st = epac_pstore_check(buf, len, seq, &count, used);
    *n = 0u;
    if (st != EPAC_OK) {
        return st;
    }
    if (count > cap) {
        return EPAC_ERR_RANGE;
    }
    for (size_t i = 0; i < count; i++) {
        epac_pstore_get_entry(buf, i, &entries[i]);
    }
    *n = count;
    return EPAC_OK;
}

epac_status_t epac_pstore_locate_last(const uint8_t *area, size_t area_len, size_t *off,
                                      size_t *len)
{
    EPAC_ASSERT(area != NULL && off != NULL && len != NULL);
    epac_status_t last = EPAC_ERR_EMPTY;
    *off = 0u;
    *len = 0u;
    size_t at = 0u;
    while (at < area_len) {
        uint32_t seq = 0u;
        size_t n = 0u;
        size_t used = 0u;
        const epac_status_t st = epac_pstore_check(&area[at], area_len - at, &seq, &n, &used);
        if (st == EPAC_ERR_EMPTY) {
            break;
        }
        *off = at;
        if (st != EPAC_OK) {
            /* damaged: as long as its header claims, if that fits, else to the end */
            const size_t claimed = (area_len - at >= 8u)
                ? epac_pstore_record_size((size_t)epac_le_get_u16(&area[at + 6u])) : area_len - at;
            *len = (claimed <= area_len - at) ? claimed : area_len - at;
            return EPAC_ERR_INPUT;
        }
        *len = used;
        last = EPAC_OK;
        at += used;
    }
    return last;
}
