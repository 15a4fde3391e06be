/*
 * epac_node.c - the drive, its protocol and its transmit queue wired into
 * one node (see epac_node.h).
 */
#include <stddef.h>
#include "epac/epac_config.h"
#include "epac/epac_node.h"
#include "epac/epac_status_fields.h"

epac_status_t epac_node_init(epac_node_t *n, const epac_config_f32_t *cfg,
                             const epac_drive_config_t *dcfg, epac_param_id_t *bad_param)
{
    EPAC_ASSERT(n != NULL);
    epac_protocol_init(&n->proto);
    epac_txq_init(&n->txq);
    const epac_status_t st = epac_drive_init(&n->drive, cfg, dcfg, bad_param);
    if (st != EPAC_OK) {
        return st;
    }
    const epac_store_report_t *boot = epac_drive_store_boot(&n->drive);
    if (boot->result != EPAC_STORE_NO_STORE) {
        epac_protocol_queue_store_response(&n->proto, &n->txq, &n->drive, EPAC_STORE_OP_BOOT,
                                           boot);
    }
    return EPAC_OK;
}

epac_status_t epac_node_tick(epac_node_t *n)
{
    EPAC_ASSERT(n != NULL);
    epac_can_frame_t f;
    for (unsigned k = 0; k < EPAC_RX_MAX_PER_TICK; k++) {
        if (epac_hal_can_receive(&f) != EPAC_OK) {
            break;
        }
        epac_protocol_receive(&n->proto, &n->txq, &n->drive, &f);
    }
    epac_drive_events_t ev = 0u;
    const epac_status_t st = epac_drive_tick(&n->drive, &ev);
    epac_protocol_report(&n->proto, &n->txq, &n->drive, ev);
    (void)epac_txq_flush(&n->txq);
    return st;
}

/* the link's fields of the snapshot (epac_status_fields.h), from p and q */
#define LINK_COPY(kind, m, t, max, src, jo, jn) st->m = (src);

void epac_node_status(const epac_node_t *n, epac_drive_status_t *st)
{
    EPAC_ASSERT(n != NULL && st != NULL);
    epac_drive_status(&n->drive, st);
    const epac_protocol_t *p = &n->proto;
    const epac_txq_t *q = &n->txq;
    EPAC_STATUS_LINK_FIELDS(LINK_COPY)
}
