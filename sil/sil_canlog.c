/*
 * sil_canlog.c - frame validity, frame length on the wire, and the
 * candump -L line of a frame.
 */
#include "sil_canlog.h"

#include <inttypes.h>
#include <stdio.h>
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

size_t sil_canlog_format(char *buf, size_t len, uint64_t t_us, const char *iface, const epac_can_frame_t *f)
{
    if (buf == NULL || len == 0u || iface == NULL || f == NULL || strlen(iface) > IFACE_MAX || f->dlc > 8u) {
        return 0u;
    }
    char id[16];
    if ((f->flags & EPAC_CAN_FLAG_ERR) != 0u) {
        (void)snprintf(id, sizeof id, "%08" PRIX32, (uint32_t)((f->id & SIL_CAN_EFF_MAX) | SIL_CAN_ERR_FLAG));
    } else if ((f->flags & EPAC_CAN_FLAG_EXT) != 0u) {
        (void)snprintf(id, sizeof id, "%08" PRIX32, (uint32_t)(f->id & SIL_CAN_EFF_MAX));
    } else {
        (void)snprintf(id, sizeof id, "%03" PRIX32, (uint32_t)(f->id & SIL_CAN_SFF_MAX));
    }
    char data[20];
    size_t n = 0;
    if ((f->flags & EPAC_CAN_FLAG_RTR) != 0u && (f->flags & EPAC_CAN_FLAG_ERR) == 0u) {
        data[n++] = 'R';
        if (f->dlc > 0u) {
            data[n++] = hex_digits[f->dlc];
        }
    } else {
        for (size_t i = 0; i < f->dlc; i++) {
            data[n++] = hex_digits[f->data[i] >> 4];
            data[n++] = hex_digits[f->data[i] & 0x0Fu];
        }
    }
    data[n] = '\0';
    const int w = snprintf(buf, len, "(%010" PRIu64 ".%06" PRIu64 ") %s %s#%s\n", t_us / 1000000u, t_us % 1000000u,
                           iface, id, data);
    if (w < 0 || (size_t)w >= len) {
        buf[0] = '\0';
        return 0u;
    }
    return (size_t)w;
}
