/*
 * f405_can_util.h - the pure parts of the bxCAN driver, tested on the host
 * (tests/test_f405_can.c): the bit timing for a bit rate from the APB1
 * clock, the 16-bit acceptance filter words for the node's ids and the
 * broadcast ids, and the bounded receive ring between the RX FIFO
 * interrupt (producer) and the control tick (consumer).
 */
#ifndef F405_CAN_UTIL_H
#define F405_CAN_UTIL_H

#include <stdbool.h>
#include <stdint.h>
#include "epac/epac_hal.h"

/* ---- bit timing ------------------------------------------------------------ */
typedef struct {
    uint16_t brp;           /**< prescaler: tq = brp / f_pclk1 */
    uint8_t tq_per_bit;     /**< 1 + ts1 + ts2 */
    uint8_t ts1;            /**< bit segment 1 [tq], 1..16 */
    uint8_t ts2;            /**< bit segment 2 [tq], 1..8 */
    uint8_t sjw;            /**< resynchronisation jump width [tq], 1..4, <= ts2 */
    uint16_t sample_permille; /**< sample point (1 + ts1) / tq_per_bit [1/1000] */
    uint32_t btr;           /**< CAN_BTR value (no loop-back, no silent mode) */
} f405_can_timing_t;

/** Exact bit timing for bitrate_bps from pclk1_hz: among 8..25 tq per bit
 *  with an integer prescaler (<= 1024), the sample point nearest 87.5 %
 *  (CiA 301's recommendation at 1 Mbit/s), then the most tq.  SJW =
 *  min(ts2, 4).  EPAC_ERR_RANGE when no exact division exists. */
epac_status_t f405_can_timing(uint32_t pclk1_hz, uint32_t bitrate_bps,
                              f405_can_timing_t *t);

/* ---- acceptance filters ------------------------------------------------------ */
/** FiR word of one 16-bit mask filter pair in dual 16-bit mask mode: bits
 *  15:0 the identifier, 31:16 the mask.  Matches standard (IDE = 0) frames
 *  whose 11-bit id agrees with id11 on the bits set in mask11; RTR is not
 *  compared (the drive counts remote frames as refused). */
uint32_t f405_can_filter16(uint16_t id11, uint16_t mask11);

/** What the hardware does with one FiR word (for the tests): does a frame
 *  with this id / IDE / RTR pass? */
bool f405_can_filter16_passes(uint32_t word, uint32_t id, bool ide, bool rtr);

/* ---- receive ring --------------------------------------------------------------- */
#ifndef F405_CAN_RING_LEN
#define F405_CAN_RING_LEN 16u   /**< frames; a power of two */
#endif
_Static_assert((F405_CAN_RING_LEN & (F405_CAN_RING_LEN - 1u)) == 0u,
               "F405_CAN_RING_LEN must be a power of two");

/** Single-producer (the RX interrupt), single-consumer (the tick) ring.
 *  head is written only by the producer, tail only by the consumer; both
 *  count frames since init and wrap modulo 2^32. */
typedef struct {
    epac_can_frame_t frame[F405_CAN_RING_LEN]; /**< storage */
    volatile uint32_t head;     /**< frames pushed */
    volatile uint32_t tail;     /**< frames popped */
    volatile uint32_t overflow; /**< frames dropped because the ring was full */
} f405_can_ring_t;

void f405_can_ring_init(f405_can_ring_t *r);
/** Producer: false (and overflow counted) when full. */
bool f405_can_ring_push(f405_can_ring_t *r, const epac_can_frame_t *f);
/** Consumer: false when empty. */
bool f405_can_ring_pop(f405_can_ring_t *r, epac_can_frame_t *f);

#endif /* F405_CAN_UTIL_H */
