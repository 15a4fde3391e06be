/*
 * epac_txq.h - the drive's transmit queue: three priority levels of frames
 * waiting for the CAN controller.  The heartbeat (and the PortStatus that
 * follows it) has a level of its own, so that no number of answers can
 * displace it; parameter and store answers and the version go to the high
 * level, telemetry to the low one.  A flush sends the levels in that order,
 * so neither answers nor telemetry can starve a heartbeat.  A push into a
 * full level drops the NEW frame (what is queued keeps its order) and counts
 * it.  Frames leave only through the HAL (epac_hal_can_send).
 */
#ifndef EPAC_TXQ_H
#define EPAC_TXQ_H

#include <stdbool.h>
#include <stdint.h>
#include "epac/epac_hal.h"

#define EPAC_TXQ_LEN 16u    /**< frames per priority level */

/** Priority levels. */
typedef enum {
    EPAC_TXQ_STATUS = 0,    /**< heartbeat, PortStatus */
    EPAC_TXQ_HIGH = 1,      /**< answers: parameter and store responses, version */
    EPAC_TXQ_LOW = 2,       /**< telemetry */
    EPAC_TXQ_LEVELS
} epac_txq_prio_t;

/** One level: a ring of frames. */
typedef struct {
    epac_can_frame_t frame[EPAC_TXQ_LEN]; /**< storage */
    uint8_t head;           /**< index of the next frame to send */
    uint8_t count;          /**< frames queued */
} epac_txq_ring_t;

typedef struct {
    epac_txq_ring_t level[EPAC_TXQ_LEVELS]; /**< by epac_txq_prio_t */
    uint32_t pushed;        /**< frames accepted into the queue, count */
    uint32_t sent;          /**< frames the HAL accepted, count */
    uint32_t overflow;      /**< frames dropped because their level was full, count */
} epac_txq_t;

/** Empty queue, counters 0. */
void epac_txq_init(epac_txq_t *q);

/** Queue f at prio; false (and counted in overflow) when that level is full.
 *  Invariant: pushed == sent + frames queued now. */
bool epac_txq_push(epac_txq_t *q, epac_txq_prio_t prio, const epac_can_frame_t *f);

/** Hand frames to the HAL, high level first, in order, until both are empty
 *  or the HAL is busy (the rest waits for the next flush).  Returns the
 *  number of frames sent. */
uint32_t epac_txq_flush(epac_txq_t *q);

/** Frames waiting at prio. */
uint32_t epac_txq_pending(const epac_txq_t *q, epac_txq_prio_t prio);

#endif /* EPAC_TXQ_H */
