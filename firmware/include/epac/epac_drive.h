/*
 * epac_drive.h - the CAN drive: the application (epac_app.h) behind the
 * protocol of firmware/protocol/epac.dbc, with a drive state machine (CiA 402
 * names where they fit), a SetVelocity watchdog, validation of every received
 * frame, parameter access, telemetry, heartbeat and a prioritised transmit
 * queue.  Frames move only through the HAL (epac_hal_can_send/receive).
 *
 * States:   SWITCH_ON_DISABLED --Enable--> OPERATION_ENABLED --Disable--> back
 *           any --EmergencyStop--> QUICK_STOP_ACTIVE (latched)
 *           OPERATION_ENABLED --watchdog/sensor/actuator/diverged--> FAULT
 *           FAULT, QUICK_STOP_ACTIVE --ClearFault--> SWITCH_ON_DISABLED
 * The force is 0 N in every state but OPERATION_ENABLED.
 */
#ifndef EPAC_DRIVE_H
#define EPAC_DRIVE_H

#include <stdbool.h>
#include <stdint.h>
#include "epac/epac_app.h"
#include "epac_hal.h"

/** Drive states; the numbers are the Heartbeat State signal. */
typedef enum {
    EPAC_STATE_SWITCH_ON_DISABLED = 0,
    EPAC_STATE_OPERATION_ENABLED = 1,
    EPAC_STATE_QUICK_STOP_ACTIVE = 2,
    EPAC_STATE_FAULT = 3,
} epac_drive_state_t;

/** Fault causes; the numbers are the Heartbeat FaultCode signal. */
typedef enum {
    EPAC_FAULT_NONE = 0,
    EPAC_FAULT_WATCHDOG = 1,
    EPAC_FAULT_SENSOR = 2,
    EPAC_FAULT_ACTUATOR = 3,
    EPAC_FAULT_DIVERGED = 4,
    EPAC_FAULT_CONFIG = 5,
} epac_fault_t;

/** ParamResponse Status values. */
typedef enum {
    EPAC_PSTATUS_OK = 0,
    EPAC_PSTATUS_UNKNOWN_ID = 1,
    EPAC_PSTATUS_OUT_OF_RANGE = 2,
    EPAC_PSTATUS_REFUSED_IN_STATE = 3,
    EPAC_PSTATUS_READ_ONLY = 4,
} epac_param_status_t;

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
};
#define EPAC_NODE_BROADCAST 63u
#define EPAC_CAN_ID(node, cmd) ((uint32_t)(((uint32_t)(node) << 5) | (uint32_t)(cmd)))

/** Drive-level parameters (ids above the compensator's, see the DBC). */
enum {
    EPAC_DPARAM_WATCHDOG_MS = 32,
    EPAC_DPARAM_TELEMETRY_HZ = 33,
    EPAC_DPARAM_HEARTBEAT_MS = 34,
};

/** Drive settings besides the compensator config. */
typedef struct {
    uint8_t node_id;        /**< 1..62 */
    uint32_t watchdog_ms;   /**< SetVelocity timeout while enabled [ms], 0 = off */
    uint32_t heartbeat_ms;  /**< heartbeat period [ms], 10..10000 */
    float telemetry_hz;     /**< telemetry rate [Hz], 0 = off, up to 1/dt */
} epac_drive_config_t;

/** Defaults: node 1, watchdog 100 ms, heartbeat 100 ms, telemetry 100 Hz. */
void epac_drive_config_default(epac_drive_config_t *dcfg);

#define EPAC_TXQ_LEN 16u    /**< frames per transmit priority level */
#define EPAC_RX_MAX_PER_TICK 32u /**< received frames handled per tick */

/** One transmit priority level: a ring of frames. */
typedef struct {
    epac_can_frame_t frame[EPAC_TXQ_LEN]; /**< storage */
    uint8_t head;           /**< next to send */
    uint8_t count;          /**< frames queued */
} epac_txq_t;

/** Counters of the drive; never reset except by init. */
typedef struct {
    uint32_t rx_frames;        /**< frames taken from the HAL */
    uint32_t rx_accepted;      /**< frames addressed to us and applied */
    uint32_t rx_rejected;      /**< frames addressed to us and refused */
    uint32_t rx_ignored;       /**< frames for other nodes / extended ids */
    uint32_t rx_error_frames;  /**< error frames seen */
    uint32_t rej_dlc;          /**< ... refused: wrong DLC */
    uint32_t rej_unknown;      /**< ... refused: unknown command or cmd id */
    uint32_t rej_not_finite;   /**< ... refused: NaN or Inf */
    uint32_t rej_range;        /**< ... refused: value out of range */
    uint32_t rej_state;        /**< ... refused: not allowed in this state */
    uint32_t tx_frames;        /**< frames the HAL accepted */
    uint32_t tx_overflow;      /**< frames dropped, queue full */
    uint32_t watchdog_trips;   /**< watchdog faults */
    uint32_t param_writes;     /**< parameter writes applied */
    uint32_t telemetry_samples; /**< telemetry samples queued */
} epac_drive_counters_t;

typedef struct {
    epac_app_t app;                 /**< the control application */
    epac_config_f32_t cfg;          /**< compensator config in force */
    epac_drive_config_t dcfg;       /**< drive settings in force */
    bool reinit_pending;            /**< a write changed cfg: re-init at the tick */
    epac_drive_state_t state;       /**< drive state */
    epac_fault_t fault;             /**< cause of FAULT (NONE otherwise) */
    uint32_t now_us;                /**< HAL time at the start of this tick */
    uint32_t last_setvel_us;        /**< time of the last accepted SetVelocity */
    uint32_t last_heartbeat_us;     /**< time of the last heartbeat */
    bool heartbeat_sent;            /**< a heartbeat went out since init */
    uint8_t heartbeat_counter;      /**< Heartbeat Counter */
    uint8_t telemetry_seq;          /**< Telemetry Seq */
    uint32_t telemetry_decim;       /**< control ticks per telemetry sample, 0 = off */
    uint32_t tick_count;            /**< ticks since init */
    uint32_t sensor_fault_run;      /**< consecutive sensor faults while enabled */
    uint16_t flags_since_hb;        /**< heartbeat flag bits collected since the last one */
    epac_txq_t txq_high;            /**< heartbeat, responses, version */
    epac_txq_t txq_low;             /**< telemetry */
    epac_drive_counters_t counters; /**< diagnostics */
} epac_drive_t;

/** Consecutive sensor faults (control periods) that fault an enabled drive. */
#define EPAC_SENSOR_FAULT_TICKS 5u

/**
 * Validate both configs (*bad_param names a bad compensator field; a bad
 * drive setting returns EPAC_ERR_RANGE with *bad_param = EPAC_PARAM_NONE) and
 * start in SWITCH_ON_DISABLED.  The drive may then be ticked.
 */
epac_status_t epac_drive_init(epac_drive_t *d, const epac_config_f32_t *cfg,
                              const epac_drive_config_t *dcfg,
                              epac_param_id_t *bad_param);

/**
 * One control period, called from the port's timer:
 *  1. take up to EPAC_RX_MAX_PER_TICK frames from the HAL and handle each
 *     (validated first; refused ones are counted and flagged, never applied);
 *  2. apply accepted parameter writes (tick boundary: the compensator is
 *     re-initialised before it runs again);
 *  3. the watchdog: enabled and no accepted SetVelocity for watchdog_ms ->
 *     FAULT(WATCHDOG), and this very tick commands 0 N;
 *  4. the control tick (epac_app_tick), force 0 N unless enabled; faults it
 *     reports move the drive to FAULT;
 *  5. telemetry and heartbeat into the queues, then the queues to the HAL,
 *     high priority first, as many as the HAL takes.
 */
epac_status_t epac_drive_tick(epac_drive_t *d);

/** Name of a state / fault (for logs and tools). */
const char *epac_drive_state_str(epac_drive_state_t s);
const char *epac_drive_fault_str(epac_fault_t f);

#endif /* EPAC_DRIVE_H */
