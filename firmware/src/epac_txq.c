/*
 * epac_txq.c - two-level transmit queue (see epac_txq.h).
 */
#include <stddef.h>
#include <string.h>
#include "epac/epac_config.h"
#include "epac/epac_txq.h"

void epac_txq_init(epac_txq_t *q)
{
    EPAC_ASSERT(q != NULL);
    memset(q, 0, sizeof(*q));
}

bool epac_txq_push(epac_txq_t *q, epac_txq_prio_t prio, const epac_can_frame_t *f)
{
    EPAC_ASSERT(q != NULL && f != NULL && (unsigned)prio < (unsigned)EPAC_TXQ_LEVELS);
    epac_txq_ring_t *r = &q->level[prio];
    if (r->count >= EPAC_TXQ_LEN) {
        q->overflow++;
        return false;
    }
    r->frame[(r->head + r->count) % EPAC_TXQ_LEN] = *f;
    r->count++;
    q->pushed++;
    return true;
}

uint32_t epac_txq_flush(epac_txq_t *q)
{
    EPAC_ASSERT(q != NULL);
    uint32_t n = 0u;
    for (unsigned p = 0u; p < (unsigned)EPAC_TXQ_LEVELS; p++) {
        epac_txq_ring_t *r = &q->level[p];
        while (r->count > 0u) {
            if (epac_hal_can_send(&r->frame[r->head]) != EPAC_OK) {
                return n;   /* busy: lower levels wait too, order is kept */
            }
            r->head = (uint8_t)((r->head + 1u) % EPAC_TXQ_LEN);
            r->count--;
            q->sent++;
            n++;
        }
    }
    return n;
}

uint32_t epac_txq_pending(const epac_txq_t *q, epac_txq_prio_t prio)
{
    EPAC_ASSERT(q != NULL && (unsigned)prio < (unsigned)EPAC_TXQ_LEVELS);
    return q->level[prio].count;
}
