/*
 * sil_canlog.c - frame validity, frame length on the wire, and the
 * candump -L line of a frame.
 */
#include "sil_canlog.h"

#include <string.h>

/* Longest interface name accepted in a log line (Linux IFNAMSIZ is 16). */
#define IFACE_MAX 31u

static const char hex_digits[] = "0123456789ABCDEF";

/* "00" .. "FF": a data byte's two hex digits per lookup. */
static const char hex_pairs[] =
    "000102030405060708090A0B0C0D0E0F101112131415161718191A1B1C1D1E1F"
    "202122232425262728292A2B2C2D2E2F303132333435363738393A3B3C3D3E3F"
    "404142434445464748494A4B4C4D4E4F505152535455565758595A5B5C5D5E5F"
    "606162636465666768696A6B6C6D6E6F707172737475767778797A7B7C7D7E7F"
    "808182838485868788898A8B8C8D8E8F909192939495969798999A9B9C9D9E9F"
    "A0A1A2A3A4A5A6A7A8A9AAABACADAEAFB0B1B2B3B4B5B6B7B8B9BABBBCBDBEBF"
    "C0C1C2C3C4C5C6C7C8C9CACBCCCDCECFD0D1D2D3D4D5D6D7D8D9DADBDCDDDEDF"
    "E0E1E2E3E4E5E6E7E8E9EAEBECEDEEEFF0F1F2F3F4F5F6F7F8F9FAFBFCFDFEFF";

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

/* Characters of v in "%010" PRIu64: 10, or its digits when it has more. */
static size_t padded10_digits_u64(uint64_t v)
{
    size_t n = 10u;
    for (uint64_t rest = v / 10000000000u; rest > 0u; rest /= 10u) {
        n++;
    }
    return n;
}

/* "00" .. "99": two decimal digits per lookup. */
static const char dec_pairs[] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";

/* v in decimal, zero-padded to `digits` characters (digits >= the digits
 * of v), at p; returns the end.  64-bit steps only while v does not fit 32
 * bits (never for a simulated run's stamps, nor for Unix time until 2106),
 * then two digits at a time. */
static char *put_dec_u64(char *p, uint64_t v, size_t digits)
{
    size_t i = digits;
    for (; i > 0u && v > UINT32_MAX; i--) {
        p[i - 1u] = (char)('0' + (int)(v % 10u));
        v /= 10u;
    }
    uint32_t w = (uint32_t)v;
    for (; i > 1u; i -= 2u) {
        const uint32_t two = w % 100u;
        w /= 100u;
        p[i - 2u] = dec_pairs[2u * two];
        p[i - 1u] = dec_pairs[2u * two + 1u];
    }
    if (i == 1u) {
        p[0] = (char)('0' + (int)(w % 10u));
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
    const size_t sec_digits = padded10_digits_u64(sec); /* %010: zero-padded to 10, wider when it must be */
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
            memcpy(p, &hex_pairs[2u * f->data[i]], 2u);
            p += 2;
        }
    }
    *p++ = '\n';
    *p = '\0';
    return (size_t)(p - buf);
}
