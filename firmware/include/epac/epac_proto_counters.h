/*
 * epac_proto_counters.h - the receive counters of the CAN protocol layer
 * (epac_protocol.h counts them) as the status snapshot reports them
 * (epac_drive_status_t.rx, filled by epac_node_status in epac_node.h).
 * A type of its own so that the drive's header can name the snapshot's
 * member without knowing the protocol.
 */
#ifndef EPAC_PROTO_COUNTERS_H
#define EPAC_PROTO_COUNTERS_H

#include <stdint.h>

/** Receive counters.  Invariants: frames = accepted + rejected + ignored +
 *  error_frames; rejected = the sum of the rej_ counters. */
typedef struct {
    uint32_t rx_frames;        /**< frames taken from the HAL */
    uint32_t rx_accepted;      /**< frames addressed to us and applied */
    uint32_t rx_rejected;      /**< frames addressed to us and refused */
    uint32_t rx_ignored;       /**< frames for other nodes / extended ids */
    uint32_t rx_error_frames;  /**< error frames seen */
    uint32_t rej_dlc;          /**< ... refused: wrong DLC */
    uint32_t rej_unknown;      /**< ... refused: unknown command, cmd id, parameter */
    uint32_t rej_not_finite;   /**< ... refused: NaN or Inf */
    uint32_t rej_range;        /**< ... refused: value out of range */
    uint32_t rej_state;        /**< ... refused: not allowed in this state */
} epac_proto_counters_t;

#endif /* EPAC_PROTO_COUNTERS_H */
