/*
 * f405_can_util.c - bit timing, filter words, receive ring (f405_can_util.h).
 */
#include <stdatomic.h>
#include <stddef.h>
#include "epac/epac_config.h"
#include "f405_can_util.h"
#include "f405_regs.h"

#define SP_TARGET_PERMILLE 875u

epac_status_t f405_can_timing(uint32_t pclk1_hz, uint32_t bitrate_bps,
                              f405_can_timing_t *t)
{
    EPAC_ASSERT(t != NULL);
    bool found = false;
    uint32_t best_err = 0u;
    for (uint32_t n = 25u; n >= 8u; n--) {
        if (bitrate_bps == 0u || pclk1_hz % (bitrate_bps * n) != 0u) {
            continue;
        }
        const uint32_t brp = pclk1_hz / (bitrate_bps * n);
        if (brp < 1u || brp > 1024u) {
            continue;
        }
        for (uint32_t ts2 = 1u; ts2 <= 8u; ts2++) {
            const uint32_t ts1 = n - 1u - ts2;
            if (ts1 < 1u || ts1 > 16u) {
                continue;
            }
            const uint32_t sp = (1000u * (1u + ts1) + n / 2u) / n;
            const uint32_t err = (sp > SP_TARGET_PERMILLE) ? sp - SP_TARGET_PERMILLE
                                                           : SP_TARGET_PERMILLE - sp;
            if (!found || err < best_err) {   /* ties keep the larger n */
                found = true;
                best_err = err;
                t->brp = (uint16_t)brp;
                t->tq_per_bit = (uint8_t)n;
                t->ts1 = (uint8_t)ts1;
                t->ts2 = (uint8_t)ts2;
                t->sjw = (uint8_t)((ts2 < 4u) ? ts2 : 4u);
                t->sample_permille = (uint16_t)sp;
            }
        }
    }
    if (!found) {
        return EPAC_ERR_RANGE;
    }
    t->btr = ((uint32_t)(t->brp - 1u) << CAN_BTR_BRP_POS) |
             ((uint32_t)(t->ts1 - 1u) << CAN_BTR_TS1_POS) |
             ((uint32_t)(t->ts2 - 1u) << CAN_BTR_TS2_POS) |
             ((uint32_t)(t->sjw - 1u) << CAN_BTR_SJW_POS);
    return EPAC_OK;
}

uint32_t f405_can_filter16(uint16_t id11, uint16_t mask11)
{
    const uint32_t id = ((uint32_t)(id11 & 0x7FFu) << CAN_F16_STID_POS);        /* IDE = 0 */
    const uint32_t mask = ((uint32_t)(mask11 & 0x7FFu) << CAN_F16_STID_POS) | CAN_F16_IDE;
    return (mask << 16) | id;
}

bool f405_can_filter16_passes(uint32_t word, uint32_t id, bool ide, bool rtr)
{
    /* the frame's 16-bit image: STID, RTR, IDE, EXID[17:15] */
    uint32_t img;
    if (ide) {
        img = (((id >> 18) & 0x7FFu) << CAN_F16_STID_POS) | CAN_F16_IDE | ((id >> 15) & 7u);
    } else {
        img = (id & 0x7FFu) << CAN_F16_STID_POS;
    }
    if (rtr) {
        img |= CAN_F16_RTR;
    }
    const uint32_t fid = word & 0xFFFFu;
    const uint32_t mask = word >> 16;
    return ((img ^ fid) & mask) == 0u;
}

void f405_can_ring_init(f405_can_ring_t *r)
{
    EPAC_ASSERT(r != NULL);
    r->head = 0u;
    r->tail = 0u;
    r->overflow = 0u;
}

bool f405_can_ring_push(f405_can_ring_t *r, const epac_can_frame_t *f)
{
    const uint32_t head = r->head;
    if (head - r->tail >= F405_CAN_RING_LEN) {
        r->overflow++;
        return false;
    }
    r->frame[head % F405_CAN_RING_LEN] = *f;
    /* the frame is stored before the consumer can see the new head */
    atomic_signal_fence(memory_order_release);
    r->head = head + 1u;
    return true;
}

bool f405_can_ring_pop(f405_can_ring_t *r, epac_can_frame_t *f)
{
    const uint32_t tail = r->tail;
    if (r->head == tail) {
        return false;
    }
    atomic_signal_fence(memory_order_acquire);
    *f = r->frame[tail % F405_CAN_RING_LEN];
    atomic_signal_fence(memory_order_release);
    r->tail = tail + 1u;
    return true;
}
