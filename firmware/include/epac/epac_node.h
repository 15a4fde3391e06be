/*
 * epac_node.h - a CAN node: the drive (epac_drive.h), its protocol layer
 * (epac_protocol.h) and its transmit queue (epac_txq.h) in one instance,
 * and the two calls a port makes: epac_node_init once, epac_node_tick once
 * per control period.  The node only wires: in each tick the frames the
 * HAL received go to the protocol, which validates them and calls the
 * drive's API; then the drive ticks and says what happened
 * (epac_drive_events_t); the protocol turns that into frames and flags;
 * the queue goes to the HAL.  The drive knows no frames, the protocol
 * reads the drive through its API only, and neither knows the node.
 *
 * The caller owns the instance (no heap); one node per drive.  Context:
 * as the drive's (epac_drive.h): every call runs in the tick's context and
 * none is reentrant.
 */
#ifndef EPAC_NODE_H
#define EPAC_NODE_H

#include "epac/epac_drive.h"
#include "epac/epac_hal.h"
#include "epac/epac_protocol.h"
#include "epac/epac_txq.h"

#define EPAC_RX_MAX_PER_TICK 32u /**< received frames handled per tick */

typedef struct {
    epac_drive_t drive;     /**< the drive; a port or a test may call its API */
    epac_protocol_t proto;  /**< the protocol layer's state */
    epac_txq_t txq;         /**< the transmit queue */
} epac_node_t;

/**
 * The protocol and the queue from scratch, then the drive
 * (epac_drive_init: the same arguments, checks and status; the power stage
 * off).  On EPAC_OK the outcome of the parameter store's load is queued as
 * a ParamStoreResponse (Op Boot) unless the port has no store; it goes out
 * with the first tick's frames, ahead of every answer of that tick.
 */
epac_status_t epac_node_init(epac_node_t *n, const epac_config_f32_t *cfg,
                             const epac_drive_config_t *dcfg, epac_param_id_t *bad_param);

/**
 * One control period, called from the port's timer (the core's one entry
 * point for a port):
 *  1. take up to EPAC_RX_MAX_PER_TICK frames from the HAL
 *     (epac_hal_can_receive), each through the protocol (validated first;
 *     refused ones are counted and flagged, never applied);
 *  2. the drive's tick (epac_drive_tick: clock, watchdog, control tick);
 *  3. its events through the protocol: telemetry, heartbeat (every
 *     heartbeat_ms, and at once in a tick that changed the state), the
 *     PortStatus that follows a heartbeat when the port's status changed;
 *  4. the queue to the HAL, heartbeat level first, as many as the HAL takes.
 * Returns the drive tick's status.
 */
epac_status_t epac_node_tick(epac_node_t *n);

/** The status snapshot: the drive's (epac_drive_status) with the link's
 *  receive and transmit counters. */
void epac_node_status(const epac_node_t *n, epac_drive_status_t *st);

#endif /* EPAC_NODE_H */
