/*
 * sil_canlog.c - frame validity, frame length on the wire, and the
 * candump -L line of a frame.
 */
#include "sil_canlog.h"

#include <string.h>

/* Longest interface name accepted in a log line (Linux IFNAMSIZ is 16). */
#define IFACE_MAX 31u

static const char hex_digits[] = "0123456789ABCDEF";

bool sil_can_frame_is_valid(const epac_can_frame_t *f)
{
    const uint8_t known = (uint8_t)(EPAC_CAN_FLAG_EXT | EPAC_CAN_FLAG_RTR | EPAC_CAN_FLAG_ERR);
    if (f == NULL || f->dlc > 8u || (f->flags & (uint8_t)~known) != 0u) {
        return false;
    }
    const bool wide = (f->flags & (EPAC_CAN_FLAG_EXT | EPAC_CAN_FLAG_ERR)) != 0u;
    return f->id <= (wide ? SIL_CAN_EFF_MAX : SIL_CAN_SFF_MAX);
}

/* Classic CAN frame fields, bits (ISO 11898-1): SOF, id, RTR, IDE, r0, DLC
 * for an 11-bit id; SOF, id 11, SRR, IDE, id 18, RTR, r1, r0, DLC for a
 * 29-bit id; then CRC 15; after the CRC (never stuffed) CRC delimiter, ACK
 * slot, ACK delimiter, EOF 7 and the 3 intermission bits. */
#define HEAD_BITS_STD (1u + 11u + 1u + 1u + 1u + 4u)
#define HEAD_BITS_EXT (1u + 11u + 1u + 1u + 18u + 1u + 1u + 1u + 4u)
#define CRC_BITS 15u
#define TRAILER_BITS (1u + 1u + 1u + 7u + 3u)

uint32_t sil_can_frame_bits(const epac_can_frame_t *f)
{
    if (!sil_can_frame_is_valid(f) || (f->flags & EPAC_CAN_FLAG_ERR) != 0u) {
        return 0u;
    }
    const uint32_t data_bits = (f->flags & EPAC_CAN_FLAG_RTR) != 0u ? 0u : 8u * (uint32_t)f->dlc;
    const uint32_t stuffed =
        ((f->flags & EPAC_CAN_FLAG_EXT) != 0u ? HEAD_BITS_EXT : HEAD_BITS_STD) + data_bits + CRC_BITS;
    return stuffed + TRAILER_BITS + (stuffed - 1u) / 4u;
}

/* Digits of v in decimal, at least 1. */
static size_t dec_digits_u64(uint64_t v)
{
    size_t n = 1u;
    while (v >= 10u) {
        v /= 10u;
        n++;
    }
    return n;
}

/* v in decimal, zero-padded to `digits` characters (digits >= the digits
 * of v), at p; returns the end.  64-bit steps only while v does not fit 32
 * bits (never for a simulated run's stamps, nor for Unix time until 2106). */
static char *put_dec_u64(char *p, uint64_t v, size_t digits)
{
    size_t i = digits;
    for (; i > 0u && v > UINT32_MAX; i--) {
        p[i - 1u] = (char)('0' + (int)(v % 10u));
        v /= 10u;
    }
    uint32_t w = (uint32_t)v;
    for (; i > 0u; i--) {
        p[i - 1u] = (char)('0' + (int)(w % 10u));
        w /= 10u;
    }
    return p + digits;
}

/* The low `digits` hex digits of v, upper case, at p; returns the end. */
static char *put_hex_u32(char *p, uint32_t v, size_t digits)
{
    for (size_t i = digits; i > 0u; i--) {
        p[i - 1u] = hex_digits[v & 0x0Fu];
        v >>= 4;
    }
    return p + digits;
}

/* Every frame of a run goes through here (bus.log), so the line is put
 * together by hand: a seventh of the time of snprintf (docs/sil-profile.md).
 * The characters are those of
 *     snprintf(buf, len, "(%010" PRIu64 ".%06" PRIu64 ") %s %s#%s\n", t_us / 1000000,
 *              t_us % 1000000, iface, ID, DATA)
 * with ID "%03" PRIX32 (standard) or "%08" PRIX32 (extended, error) and DATA
 * as sil_canlog.h says; tests/test_canlog.c holds the two to the same bytes. */
size_t sil_canlog_format(char *buf, size_t len, uint64_t t_us, const char *iface, const epac_can_frame_t *f)
{
    if (buf == NULL || len == 0u || iface == NULL || f == NULL || f->dlc > 8u) {
        return 0u;
    }
    const size_t iface_len = strlen(iface);
    if (iface_len > IFACE_MAX) {
        return 0u;
    }
    const uint64_t sec = t_us / 1000000u;
    size_t sec_digits = dec_digits_u64(sec);
    if (sec_digits < 10u) {
        sec_digits = 10u; /* %010: zero-padded to 10, wider when it must be */
    }
    uint32_t id = 0u;
    size_t id_digits = 8u;
    if ((f->flags & EPAC_CAN_FLAG_ERR) != 0u) {
        id = (uint32_t)((f->id & SIL_CAN_EFF_MAX) | SIL_CAN_ERR_FLAG);
    } else if ((f->flags & EPAC_CAN_FLAG_EXT) != 0u) {
        id = (uint32_t)(f->id & SIL_CAN_EFF_MAX);
    } else {
        id = (uint32_t)(f->id & SIL_CAN_SFF_MAX);
        id_digits = 3u;
    }
    const bool remote = (f->flags & EPAC_CAN_FLAG_RTR) != 0u && (f->flags & EPAC_CAN_FLAG_ERR) == 0u;
    const size_t data_chars = remote ? (f->dlc > 0u ? 2u : 1u) : 2u * (size_t)f->dlc;
    /* "(" sec "." usec6 ") " iface " " id "#" data "\n" */
    const size_t total = 1u + sec_digits + 1u + 6u + 2u + iface_len + 1u + id_digits + 1u + data_chars + 1u;
    if (total >= len) {
        buf[0] = '\0';
        return 0u;
    }
    char *p = buf;
    *p++ = '(';
    p = put_dec_u64(p, sec, sec_digits);
    *p++ = '.';
    p = put_dec_u64(p, t_us % 1000000u, 6u);
    *p++ = ')';
    *p++ = ' ';
    memcpy(p, iface, iface_len);
    p += iface_len;
    *p++ = ' ';
    p = put_hex_u32(p, id, id_digits);
    *p++ = '#';
    if (remote) {
        *p++ = 'R';
        if (f->dlc > 0u) {
            *p++ = hex_digits[f->dlc];
        }
    } else {
        for (size_t i = 0; i < f->dlc; i++) {
            *p++ = hex_digits[f->data[i] >> 4];
            *p++ = hex_digits[f->data[i] & 0x0Fu];
        }
    }
    *p++ = '\n';
    *p = '\0';
    return (size_t)(p - buf);
}
