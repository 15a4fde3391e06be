/*
 * epac_protocol.h - the drive's CAN protocol layer (firmware/protocol/
 * epac.dbc): it only translates.  A received frame is validated (id space,
 * DLC, command value, NaN/Inf, the DBC's signal ranges) and turned into a
 * call of the drive's API (epac_drive.h), whose answer decides whether the
 * frame counts as accepted or as refused, and why; a refused frame is never
 * applied.  The periodic frames and the heartbeat's flags are built from
 * what the drive's tick reports (epac_drive_events_t) and what the drive's
 * read-only API gives (its control sample, state, fault, settings, the
 * port's status); the answers from the drive calls' results.  The layer
 * never reads the drive's fields.  The state machine lives in the drive,
 * the transmit queue in epac_txq.h: every function takes the layer's own
 * state, the queue its frames go to and the drive, explicitly (the node,
 * epac_node.h, owns all three).  Packing and unpacking use the C codec that
 * cantools generates from the DBC at build time (epac_can.h), and every
 * signal range the layer clamps to or checks comes from the DBC
 * (epac_can_limits.h).
 *
 * Id space: frame id = node_id << 5 | cmd_id, node 1..62, 63 = broadcast.
 */
#ifndef EPAC_PROTOCOL_H
#define EPAC_PROTOCOL_H

#include <stdbool.h>
#include <stdint.h>
#include "epac/epac_drive.h"
#include "epac/epac_hal.h"
#include "epac/epac_proto_counters.h"
#include "epac/epac_txq.h"

/** Protocol command ids (low 5 bits of the frame id). */
enum {
    EPAC_CMD_COMMAND = 0,
    EPAC_CMD_SET_VELOCITY = 1,
    EPAC_CMD_HEARTBEAT = 2,
    EPAC_CMD_PARAM_READ = 3,
    EPAC_CMD_PARAM_WRITE = 4,
    EPAC_CMD_PARAM_RESPONSE = 5,
    EPAC_CMD_VERSION_QUERY = 6,
    EPAC_CMD_VERSION = 7,
    EPAC_CMD_TELEMETRY_A = 8,
    EPAC_CMD_TELEMETRY_B = 9,
    EPAC_CMD_TELEMETRY_C = 10,
    EPAC_CMD_PARAM_SAVE = 11,
    EPAC_CMD_PARAM_LOAD = 12,
    EPAC_CMD_PARAM_STORE_RESPONSE = 13,
    EPAC_CMD_PORT_STATUS_QUERY = 14,
    EPAC_CMD_PORT_STATUS = 15,
    EPAC_CMD_TELEMETRY_D = 16,
    EPAC_CMD_SET_FORCE = 17,
    EPAC_CMD_PARAM_STAGE = 18,
    EPAC_CMD_PARAM_COMMIT = 19,
    EPAC_CMD_PARAM_COMMIT_RESPONSE = 20,
    EPAC_CMD_PARAM_REFUSAL = 21,
};
#define EPAC_NODE_BROADCAST 63u
#define EPAC_CAN_ID(node, cmd) ((uint32_t)(((uint32_t)(node) << 5) | (uint32_t)(cmd)))

/** ParamResponse, ParamCommitResponse and ParamRefusal Status values. */
typedef enum {
    EPAC_PSTATUS_OK = 0,
    EPAC_PSTATUS_UNKNOWN_ID = 1,
    EPAC_PSTATUS_OUT_OF_RANGE = 2,     /**< a value outside its range (ParamRefusal: which end) */
    EPAC_PSTATUS_REFUSED_IN_STATE = 3, /**< not SwitchOnDisabled */
    EPAC_PSTATUS_READ_ONLY = 4,
    EPAC_PSTATUS_UNSTABLE = 5,         /**< a stability bound of the combination fails */
    EPAC_PSTATUS_INCONSISTENT = 6,     /**< two values contradict (f_M < f_m, braking) */
    EPAC_PSTATUS_PORT_REFUSED = 7,     /**< the port refused the settings */
    EPAC_PSTATUS_NO_STAGE = 8,         /**< an atomic set's frame with no stage open */
    EPAC_PSTATUS_STAGE_OPEN = 9,       /**< refused while a stage is open */
    EPAC_PSTATUS_COUNT_MISMATCH = 10,  /**< a Commit's Count is not the stage's */
} epac_param_status_t;

/** ParamResponse / ParamRefusal Op values. */
#define EPAC_POP_READ 0u
#define EPAC_POP_WRITE 1u
#define EPAC_POP_STAGE 2u

/** ParamCommit / ParamCommitResponse Op values. */
#define EPAC_COMMIT_OP_BEGIN 0u
#define EPAC_COMMIT_OP_COMMIT 1u
#define EPAC_COMMIT_OP_ABORT 2u
#define EPAC_COMMIT_OP_DEFAULTS 3u

/** Heartbeat flag bits (the order of the flag signals in the DBC). */
#define EPAC_HBF_RX_REJECTED 0x01u  /**< a received frame was refused */
#define EPAC_HBF_TX_OVERFLOW 0x02u  /**< the transmit queue dropped a frame */
#define EPAC_HBF_SATURATED 0x04u    /**< the force limit clipped */
#define EPAC_HBF_ADAPT_FROZEN 0x08u /**< anti-windup held α̂ */
#define EPAC_HBF_PARAM_REFUSED 0x20u /**< a parameter access was refused */
#define EPAC_HBF_PORT_ALARM 0x40u   /**< the port is in trouble or lost something (PortStatus) */

/** The layer's own state. */
typedef struct {
    epac_proto_counters_t counters; /**< receive diagnostics */
    uint16_t hb_flags;         /**< EPAC_HBF_* collected since the last heartbeat */
    uint8_t hb_counter;        /**< Heartbeat Counter of the next heartbeat */
    uint8_t telemetry_seq;     /**< Seq of the next telemetry sample */
    epac_store_report_t store_last; /**< the outcome of the last ParamSave/ParamLoad
                                         frame (here, off the tick's stack) */
    epac_param_fault_t fault_last;  /**< the reason of the last refused parameter
                                         access or commit (off the tick's stack) */
} epac_protocol_t;

/** Counters, flags and sequence numbers to 0. */
void epac_protocol_init(epac_protocol_t *p);

/** Handle one received frame for drive d: ignore it (another node, an
 *  extended id), count an error frame, or validate it and call the drive;
 *  count the outcome, raise the flags it calls for; answer parameter
 *  accesses (a refused write or stage also by a ParamRefusal that names
 *  the constraint and its bound), atomic sets (ParamStage, ParamCommit:
 *  ParamCommitResponse), store operations, version and port status
 *  queries into q. */
void epac_protocol_receive(epac_protocol_t *p, epac_txq_t *q, epac_drive_t *d,
                           const epac_can_frame_t *f);

/** What a drive tick reported (events, EPAC_DRIVE_EV_*), into frames and
 *  flags, in this order: the tick's flags (Saturated, AdaptFrozen,
 *  PortAlarm) joined to those collected; the telemetry sample when due;
 *  the heartbeat when due; the PortStatus of epac_drive_port when it
 *  changed. */
void epac_protocol_report(epac_protocol_t *p, epac_txq_t *q, const epac_drive_t *d,
                          epac_drive_events_t events);

/** Queue TelemetryA/B/C/D of one sample (one Seq): the drive's control
 *  sample of this tick (epac_drive_sample). */
void epac_protocol_queue_telemetry(epac_protocol_t *p, epac_txq_t *q, const epac_drive_t *d);

/** Queue a Heartbeat of the drive's state, fault and settings, and of the
 *  counters (the layer's refusals, the queue's overflows) as they are now;
 *  the collected flags start afresh. */
void epac_protocol_queue_heartbeat(epac_protocol_t *p, epac_txq_t *q, const epac_drive_t *d);

/** Queue a PortStatus of *ps. */
void epac_protocol_queue_port_status(epac_protocol_t *p, epac_txq_t *q, const epac_drive_t *d,
                                     const epac_port_status_t *ps);

/** The ParamResponse / ParamCommitResponse Status of a drive call's status
 *  and the reason it gave. */
epac_param_status_t epac_protocol_param_status(epac_status_t st, const epac_param_fault_t *fault);

/** Queue a ParamStoreResponse of *rep for operation op; a result other
 *  than OK raises ParamRefused. */
void epac_protocol_queue_store_response(epac_protocol_t *p, epac_txq_t *q, const epac_drive_t *d,
                                        epac_store_op_t op, const epac_store_report_t *rep);

#endif /* EPAC_PROTOCOL_H */
