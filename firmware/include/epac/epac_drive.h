/*
 * epac_drive.h - the drive: the control application (epac_app.h) behind a
 * state machine (CiA 402 names where they fit), a SetVelocity watchdog and
 * the drive's settings.  The drive knows no frames: its tick says what
 * happened (epac_drive_events_t) and its state is read through the
 * accessors below; the CAN protocol (epac_protocol.h) turns frames into
 * calls of this API and packs those events, the accessors and the control
 * sample into frames, and the node (epac_node.h) ties the three together
 * for a port.  A port without CAN, or a test, calls the same API directly.
 *
 * States:   SWITCH_ON_DISABLED --Enable--> OPERATION_ENABLED --Disable--> back
 *           any --EmergencyStop--> QUICK_STOP_ACTIVE (latched)
 *           OPERATION_ENABLED --watchdog--> FAULT
 *           OPERATION_ENABLED, STOPPING --sensor/actuator/diverged/overspeed--> FAULT
 *           FAULT, QUICK_STOP_ACTIVE --ClearFault--> SWITCH_ON_DISABLED
 * Stops: with stop_cat 1 (the default) a Disable, an EmergencyStop and the
 * watchdog do not cut the force at once: the drive enters STOPPING, whose
 * set-point ramps from the measured velocity to 0 at the braking
 * deceleration (a_max, or half what the force limit gives the mass,
 * whichever is smaller), and enters the stop's target (SWITCH_ON_DISABLED,
 * QUICK_STOP_ACTIVE, FAULT) once the axis stands still, or
 * EPAC_STOP_SETTLE_S after the ramp ended (a stop of category 1, as CiA
 * 402's disable and quick-stop options 1 and 2).  stop_cat 0 cuts at once
 * (category 0).  A travel limit always brakes (category 1) and ends in
 * FAULT(TRAVEL_LIMIT).  Faults that make the control untrustworthy (sensor,
 * actuator, divergence, overspeed) cut at once, also while stopping.
 * The force mode (EPAC_MODE_FORCE): SetForce instead of SetVelocity (each
 * refused in the other's modes), the same watchdog, limits and stops; a
 * stop's ramp is tracked by the PI law (epac_app.h).
 * During a stop, Enable, ClearFault, SetVelocity and SetForce are refused (state);
 * an EmergencyStop makes its target QUICK_STOP_ACTIVE; the fault code is
 * the stop's cause, and the first cause stays.
 * Invariant, after every call: the application drives (is enabled) exactly
 * in OPERATION_ENABLED and STOPPING; in every other state the force is 0 N.
 *
 * One config in force: the compensator's is app.cfg (with the port's force
 * limit applied, epac_app_init), the drive's is dcfg; parameter reads return
 * those values, writes validate a copy and apply it at once (only while
 * SWITCH_ON_DISABLED, so nothing runs on a half-applied config); an atomic
 * set (epac_drive_stage_*) stages values and validates them with the rest
 * as a whole at its commit, all or nothing.
 *
 * Context: every function here runs in the tick's context (the port's timer
 * interrupt, or the SIL loop); none is reentrant.
 */
#ifndef EPAC_DRIVE_H
#define EPAC_DRIVE_H

#include <stdbool.h>
#include <stdint.h>
#include "epac/epac_app.h"
#include "epac/epac_param_record.h"
#include "epac/epac_param_stage.h"
#include "epac/epac_proto_counters.h"
#include "epac/epac_hal.h"

/** Drive states; the numbers are the Heartbeat State signal. */
typedef enum {
    EPAC_STATE_SWITCH_ON_DISABLED = 0,
    EPAC_STATE_OPERATION_ENABLED = 1,
    EPAC_STATE_QUICK_STOP_ACTIVE = 2,
    EPAC_STATE_FAULT = 3,
    EPAC_STATE_STOPPING = 4,        /**< a category 1 stop: decelerating within
                                         the force limit to standstill, then the
                                         force is cut and the stop's target
                                         state entered */
} epac_drive_state_t;

/** Fault causes; the numbers are the Heartbeat FaultCode signal. */
typedef enum {
    EPAC_FAULT_NONE = 0,
    EPAC_FAULT_WATCHDOG = 1,
    EPAC_FAULT_SENSOR = 2,
    EPAC_FAULT_ACTUATOR = 3,
    EPAC_FAULT_DIVERGED = 4,
    EPAC_FAULT_CONFIG = 5,
    EPAC_FAULT_OVERSPEED = 6,
    EPAC_FAULT_TRAVEL_LIMIT = 7,    /**< the axis was braked at a travel limit */
} epac_fault_t;

/** Drive commands; the numbers are the Command signal's values. */
typedef enum {
    EPAC_DRIVE_CMD_ENABLE = 1,
    EPAC_DRIVE_CMD_DISABLE = 2,
    EPAC_DRIVE_CMD_CLEAR_FAULT = 3,
    EPAC_DRIVE_CMD_EMERGENCY_STOP = 4,
} epac_drive_cmd_t;

/** What a parameter-store operation found; the numbers are the
 *  ParamStoreResponse Status signal. */
typedef enum {
    EPAC_STORE_OK = 0,               /**< saved / loaded */
    EPAC_STORE_REFUSED_IN_STATE = 1, /**< not SwitchOnDisabled: nothing done */
    EPAC_STORE_NO_STORE = 2,         /**< the port has no parameter store */
    EPAC_STORE_EMPTY = 3,            /**< nothing stored: the settings stay as they are */
    EPAC_STORE_CORRUPT = 4,          /**< the stored record is damaged (CRC, layout) */
    EPAC_STORE_INVALID = 5,          /**< a stored value was refused by validation */
    EPAC_STORE_IO_ERROR = 6,         /**< the port could not read or write its store */
} epac_store_result_t;

/** ParamStoreResponse Op values: which operation a report answers. */
typedef enum {
    EPAC_STORE_OP_SAVE = 0,
    EPAC_STORE_OP_LOAD = 1,
    EPAC_STORE_OP_BOOT = 2,          /**< the load epac_drive_init did */
} epac_store_op_t;

/** The outcome of a save or load. */
typedef struct epac_store_report {
    epac_store_result_t result;      /**< what happened */
    uint8_t count;                   /**< parameters in the record (0 if none) */
    epac_param_id_t bad_param;       /**< the refused parameter (INVALID), else NONE */
    uint32_t seq;                    /**< sequence number of the record read or written */
} epac_store_report_t;

/** What a tick did that the bus reports, a bit set (epac_drive_tick's
 *  *events): the protocol turns it into frames and heartbeat flags. */
typedef uint32_t epac_drive_events_t;
#define EPAC_DRIVE_EV_STATE_CHANGED 0x01u /**< the state changed since the last heartbeat
                                               (always with EPAC_DRIVE_EV_HEARTBEAT) */
#define EPAC_DRIVE_EV_SATURATED 0x02u     /**< enabled, and the force limit clipped */
#define EPAC_DRIVE_EV_ADAPT_FROZEN 0x04u  /**< anti-windup held the adaptation since the
                                               last heartbeat (with EPAC_DRIVE_EV_HEARTBEAT) */
#define EPAC_DRIVE_EV_PORT_ALARM 0x08u    /**< the port polled for this heartbeat is in
                                               trouble now or lost something since the
                                               last PortStatus (with EPAC_DRIVE_EV_HEARTBEAT) */
#define EPAC_DRIVE_EV_TELEMETRY 0x10u     /**< a telemetry sample is due (epac_drive_sample) */
#define EPAC_DRIVE_EV_HEARTBEAT 0x20u     /**< a heartbeat is due */
#define EPAC_DRIVE_EV_PORT_STATUS 0x40u   /**< the port's status changed since it was last
                                               reported: a PortStatus of epac_drive_port
                                               follows the heartbeat (with
                                               EPAC_DRIVE_EV_HEARTBEAT) */

/** Consecutive sensor faults (control periods) that fault an enabled drive. */
#define EPAC_SENSOR_FAULT_TICKS 5u

/** A category 1 stop cuts the force this long after its ramp reached 0 even
 *  if the axis has not come to a standstill [s]. */
#define EPAC_STOP_SETTLE_S 0.2f

/** Counters of the drive proper; never reset except by init. */
typedef struct {
    uint32_t watchdog_trips;   /**< watchdog faults */
    uint32_t param_writes;     /**< parameter writes applied */
    uint32_t telemetry_samples; /**< telemetry samples due (EPAC_DRIVE_EV_TELEMETRY) */
    uint32_t heartbeats;       /**< heartbeats due (EPAC_DRIVE_EV_HEARTBEAT) */
    uint32_t param_saves;      /**< parameter records written to the store */
    uint32_t param_loads;      /**< parameter records loaded (boot included) */
    uint32_t port_reports;     /**< PortStatus reports due (EPAC_DRIVE_EV_PORT_STATUS) */
    uint32_t travel_stops;     /**< stops a travel limit started */
} epac_drive_counters_t;

/** The read-only status snapshot (for the SIL, the PIL link, the tools):
 *  what the drive does, as it does it, and the counters of the link it is
 *  reached over.  rx and tx_* are the node's (epac_node_status fills them;
 *  the drive alone, epac_drive_status, reports them as 0). */
typedef struct epac_drive_status {
    epac_drive_state_t state;   /**< drive state */
    epac_fault_t fault;         /**< cause of FAULT (NONE otherwise) */
    uint32_t tick_count;        /**< ticks since init */
    float v_m_per_s;            /**< measured velocity of the last tick [m/s] */
    float vd_m_per_s;           /**< set-point v_d in use at the last tick [m/s] */
    float vd_dot_m_per_s2;      /**< set-point v̇_d in use [m/s^2] */
    float u_n;                  /**< force commanded at the last tick [N] (0 unless enabled) */
    float vhat_m_per_s;         /**< observer v̂ [m/s] */
    float zhat_m;               /**< observer ẑ [m] */
    float alpha_hat;            /**< adapted α̂ [-] */
    float e_o_m_per_s;          /**< observer error e_o = v - v̂ [m/s] */
    bool saturated;             /**< the last force was clipped by the limit */
    epac_drive_counters_t drive; /**< drive counters */
    epac_proto_counters_t rx;   /**< receive counters (the node's) */
    uint32_t tx_pushed;         /**< frames queued for transmission (the node's) */
    uint32_t tx_sent;           /**< frames the HAL accepted (the node's) */
    uint32_t tx_overflow;       /**< frames dropped, queue full (the node's) */
    epac_app_counters_t app;    /**< application counters */
    epac_comp_counters_t comp;  /**< compensator counters */
    uint32_t adapt_frozen;      /**< anti-windup skips of α̂ */
    epac_port_status_t port;    /**< the port's status as last polled (heartbeat) */
    epac_store_report_t store_boot; /**< what the load at init found */
    bool store_bad;             /**< the settings in force are not the stored ones:
                                     the store's record was unusable at init or at
                                     the last ParamLoad (FlagParamStoreBad) */
    float pos_m;                /**< axis position [m] (0 unless pos_valid) */
    bool pos_valid;             /**< the port gives encoder counts */
    epac_drive_state_t stop_target; /**< where a stop under way ends (STOPPING) */
    uint8_t setpoint_limited;   /**< EPAC_SP_* of the last tick (epac_setpoint.h) */
    bool model_bad;             /**< the robust mode's model monitor, while enabled
                                     (FlagModelBad; epac_robust.h) */
} epac_drive_status_t;

/** The control sample of the last tick, the part of the snapshot that
 *  telemetry reports (TelemetryA/B/C). */
typedef struct epac_drive_sample {
    float v_m_per_s;            /**< measured velocity [m/s] */
    float vd_m_per_s;           /**< set-point v_d in use [m/s] */
    float u_n;                  /**< force commanded [N] */
    float alpha_hat;            /**< adapted α̂ [-] */
    float zhat_m;               /**< observer ẑ [m] */
    float e_o_m_per_s;          /**< observer error e_o = v - v̂ [m/s] */
    float pos_m;                /**< axis position [m] (0 unless pos_valid) */
    bool pos_valid;             /**< the port gives encoder counts */
    epac_drive_state_t state;   /**< drive state after the tick */
    epac_fault_t fault;         /**< fault cause after the tick */
    bool saturated;             /**< the force was clipped */
    bool model_bad;             /**< the robust mode's model monitor */
    bool travel_brake;          /**< a travel limit brakes the axis */
    bool setpoint_limited;      /**< the set-point in use was limited */
} epac_drive_sample_t;

typedef struct epac_drive {
    epac_app_t app;                 /**< the control application; app.cfg is
                                         the compensator config in force */
    epac_drive_config_t dcfg;       /**< drive settings in force */
    epac_drive_state_t state;       /**< drive state */
    epac_fault_t fault;             /**< cause of FAULT (NONE otherwise) */
    uint32_t now_us;                /**< HAL time of this tick, read as it starts (after
                                         the period's frames) [us] */
    uint32_t half_period_us;        /**< half the control period, the tolerance of
                                         the watchdog's and heartbeat's decisions [us] */
    uint32_t last_setvel_us;        /**< time of the last accepted SetVelocity (or
                                         SetForce: the watchdog's stamp) */
    uint32_t last_heartbeat_us;     /**< time of the last heartbeat */
    bool heartbeat_sent;            /**< a heartbeat went out since init */
    uint32_t frozen_reported;       /**< epac_compensator_frozen_count at the last heartbeat */
    bool state_changed;             /**< the state changed since the last heartbeat */
    uint32_t telemetry_decim;       /**< control ticks per telemetry sample, 0 = off */
    uint32_t tick_count;            /**< ticks since init */
    uint32_t sensor_fault_run;      /**< consecutive sensor faults while enabled */
    epac_drive_state_t stop_target; /**< where a stop under way ends (STOPPING) */
    uint32_t stop_ticks;            /**< ticks since its ramp reached 0 */
    float brake_m_per_s2;           /**< deceleration of stops and travel limits
                                         [m/s^2] (0: none, stops cut at once) */
    epac_drive_counters_t counters; /**< diagnostics */
    epac_settings_t scratch;        /**< the copy a parameter write or load validates
                                         (kept here, off the tick interrupt's stack) */
    uint8_t record[EPAC_PARAM_RECORD_MAX_BYTES]; /**< a stored record being read/written */
    uint32_t store_seq;             /**< sequence number of the record last loaded/saved */
    epac_store_report_t store_boot; /**< what the load at init found */
    bool store_bad;                 /**< see epac_drive_status_t.store_bad */
    epac_port_status_t port;        /**< the port's status last polled */
    epac_port_status_t port_reported; /**< ... and last sent in a PortStatus (initially
                                         the nominal status: all 0, crystal clock) */
    epac_param_stage_t stage;       /**< the atomic set being staged (epac_param_stage.h) */
    epac_settings_t factory;        /**< the defaults epac_drive_init was given: what
                                         epac_drive_param_defaults puts back */
    uint32_t defaults_applied;      /**< factory resets done (epac_drive_param_defaults) */
} epac_drive_t;

/**
 * Validate the drive settings (epac_drive_config_validate) and build the
 * application from cfg (epac_app_init, which validates it); *bad_param names
 * a bad field of either (may be NULL).  Starts in SWITCH_ON_DISABLED, the
 * power stage off (epac_hal_motor_enable(false)).
 *
 * cfg and dcfg are the defaults: then the port's parameter store is read
 * (epac_hal_param_store_read) and a stored record replaces them, all or
 * nothing, through the same checks as a parameter write
 * (epac_param_record_apply).  A record that cannot be used leaves the
 * defaults in force and sets store_bad (the heartbeat's FlagParamStoreBad);
 * store_boot in the status snapshot (and epac_drive_store_boot) says what
 * was found, and the node reports every outcome but "no store" by a
 * ParamStoreResponse (Op Boot) that goes out in the first tick.
 */
epac_status_t epac_drive_init(epac_drive_t *d, const epac_config_f32_t *cfg,
                              const epac_drive_config_t *dcfg,
                              epac_param_id_t *bad_param);

/**
 * One control period, called once per period by the node (epac_node_tick),
 * after the period's received frames went through the protocol:
 *  1. read the clock (after the frames, so that every stamp they took lies
 *     before it), then the watchdog: enabled and no accepted SetVelocity
 *     (SetForce in the force mode) for
 *     watchdog_ms -> FAULT(WATCHDOG), and this very tick commands 0 N.  The
 *     watchdog's and the heartbeat's periods are decided to the tick, with
 *     half a control period of tolerance, so that a clock that runs while
 *     the tick runs (a free-running timer) decides as one held still would;
 *     differences are taken modulo 2^32 (the clock wraps);
 *  2. the control tick (epac_app_tick), force 0 N unless enabled; faults it
 *     reports move the drive to FAULT;
 *  3. what the bus is to report, into *events (EPAC_DRIVE_EV_*, all other
 *     bits 0): a telemetry sample every 1/telemetry_hz, in step with tick 0;
 *     a heartbeat every heartbeat_ms and at once in a tick that changed the
 *     state, for which the port's status is polled (epac_hal_port_status)
 *     and compared with the one last reported.
 * Returns the control tick's status (EPAC_OK, or the fault it reported).
 */
epac_status_t epac_drive_tick(epac_drive_t *d, epac_drive_events_t *events);

/** A drive command.  EPAC_OK when done (or already so: Enable while enabled,
 *  Disable while disabled); EPAC_ERR_STATE when refused in this state
 *  (Enable from FAULT or QUICK_STOP_ACTIVE, Disable there); EPAC_ERR_RANGE
 *  for a value that is no command; EPAC_ERR_ACTUATOR when the port refused
 *  to switch the power stage on (the drive is then in FAULT, Actuator).
 *  Enable restarts the watchdog and the sensor-fault count and resets the
 *  estimator. */
epac_status_t epac_drive_command(epac_drive_t *d, epac_drive_cmd_t cmd);

/** A new set-point (from the next tick on); with epac_drive_set_force the
 *  only call that feeds the watchdog.  EPAC_ERR_STATE while STOPPING or in
 *  the force mode (EPAC_MODE_FORCE), EPAC_ERR_NOT_FINITE, or EPAC_ERR_RANGE
 *  when |vd| > v_max or v_d points further out than the axis could stop
 *  inside the travel from: refused, nothing changes. */
epac_status_t epac_drive_set_velocity(epac_drive_t *d, float vd_m_per_s, float vd_dot_m_per_s2);

/** The force mode's force set-point f_d [N] and the rate [N/s] at which
 *  the set-point in use goes to it (0: at once; from the next tick on,
 *  applied within the force limit, epac_app_set_force); feeds the watchdog as
 *  epac_drive_set_velocity does.  EPAC_ERR_STATE unless OPERATION_ENABLED
 *  in the force mode (an Enable starts from f_d = 0, and a stop ramps the
 *  velocity whatever the master sends), EPAC_ERR_NOT_FINITE, or
 *  EPAC_ERR_RANGE for a negative rate or a force under which the axis
 *  could no longer stop inside the travel: refused, nothing changes. */
epac_status_t epac_drive_set_force(epac_drive_t *d, float f_n, float f_rate_n_per_s);

/** The value in force of any parameter; EPAC_ERR_UNKNOWN_PARAM. */
epac_status_t epac_drive_param_read(const epac_drive_t *d, epac_param_id_t id, float *value);

/**
 * Write a parameter from outside (CAN): EPAC_ERR_UNKNOWN_PARAM,
 * EPAC_ERR_READ_ONLY (dt is the port's timer, node_id the port's wiring),
 * EPAC_ERR_STATE unless SWITCH_ON_DISABLED, or validation's status for the
 * value (the same checks as at init; *bad_param names the field that failed,
 * may be NULL).  On EPAC_OK the new config is in force at once: the
 * compensator is rebuilt (estimates reset, as at every Enable).
 */
epac_status_t epac_drive_param_write(epac_drive_t *d, epac_param_id_t id, float value,
                                     epac_param_id_t *bad_param);

/** epac_drive_param_write with the whole reason of a refusal: *fault (may
 *  be NULL) names the parameter, the constraint and its bound
 *  (epac_param_fault_t; for a refusal in this state or of the id, the
 *  constraint is NONE, or STAGE_OPEN while a stage is open).  Refused with
 *  EPAC_ERR_STAGE_OPEN while an atomic set is staged (it waits for its
 *  Commit or Abort: the stage is validated against the settings in force
 *  at its Commit). */
epac_status_t epac_drive_param_write_fault(epac_drive_t *d, epac_param_id_t id, float value,
                                           epac_param_fault_t *fault);

/**
 * Atomic parameter sets (docs/protocol.md "Atomic parameter sets"): Begin,
 * values staged one by one, then one Commit that validates the settings in
 * force with every staged value as a whole and applies all or nothing.
 * Only in SWITCH_ON_DISABLED; a stage is discarded when the drive leaves
 * it (EPAC_STAGE_END_STATE) and when untouched for
 * EPAC_PARAM_STAGE_TIMEOUT_MS (checked by the tick: EXPIRED).  A node reset
 * loses it (RAM).  While one is open, ParamWrite, ParamLoad, a second Begin
 * and Defaults are refused (EPAC_ERR_STAGE_OPEN); reads and ParamSave are
 * not (they neither change nor depend on the stage).
 *
 * epac_drive_stage_begin: EPAC_OK (open, empty), EPAC_ERR_STATE,
 * EPAC_ERR_STAGE_OPEN (the open one stays).
 */
epac_status_t epac_drive_stage_begin(epac_drive_t *d);

/** Stage value for id (replacing a value staged for it before).
 *  EPAC_ERR_NO_STAGE, EPAC_ERR_STATE, EPAC_ERR_UNKNOWN_PARAM,
 *  EPAC_ERR_READ_ONLY, or the value's own check (finite, the table's range:
 *  epac_param_check_value, *fault says which bound): a refused value is
 *  not staged and the stage stays open (the Commit's count then tells the
 *  master's and the drive's apart).  *fault may be NULL. */
epac_status_t epac_drive_stage_put(epac_drive_t *d, epac_param_id_t id, float value,
                                   epac_param_fault_t *fault);

/** Commit the stage: count is the number of parameters the master staged.
 *  The stage closes whatever the outcome.  EPAC_ERR_NO_STAGE (*fault's
 *  constraint says why: EPAC_CONSTRAINT_STAGE_*, the last stage's end),
 *  EPAC_ERR_STATE, EPAC_ERR_COUNT (count differs: a lost or refused
 *  ParamStage; bound = the drive's count), or validation's or the port's
 *  refusal of the whole (epac_settings_check, *fault names the parameter,
 *  constraint and bound): then nothing changed.  EPAC_OK: every staged
 *  value is in force (the compensator rebuilt once if any of its
 *  parameters was staged).  *applied (may be NULL) gets the number of
 *  entries staged. */
epac_status_t epac_drive_stage_commit(epac_drive_t *d, uint32_t count, epac_param_fault_t *fault,
                                      uint32_t *applied);

/** Abort the stage: EPAC_OK (*discarded, may be NULL, gets its entries) or
 *  EPAC_ERR_NO_STAGE. */
epac_status_t epac_drive_stage_abort(epac_drive_t *d, uint32_t *discarded);

/** Factory reset: the defaults epac_drive_init was given in force (as a
 *  Commit of all of them would: all or nothing, the port takes the board's
 *  settings).  The store is not written (a ParamSave after it is).  Only in
 *  SWITCH_ON_DISABLED (EPAC_ERR_STATE) with no stage open
 *  (EPAC_ERR_STAGE_OPEN); EPAC_ERR_PORT when the port refuses (nothing
 *  changed). */
epac_status_t epac_drive_param_defaults(epac_drive_t *d, epac_param_fault_t *fault);

/** The stage and its counters (read-only). */
const epac_param_stage_t *epac_drive_stage(const epac_drive_t *d);

/** ParamSave: write the settings in force (every parameter writable over
 *  CAN) to the port's store as a record with the next sequence number.
 *  Only in SWITCH_ON_DISABLED (EPAC_ERR_STATE otherwise: the store is never
 *  written while the power stage may be on); else the HAL's status
 *  (EPAC_ERR_UNSUPPORTED, EPAC_ERR_STATE, EPAC_ERR_INPUT).  rep (may be
 *  NULL) gets the outcome.  A successful save clears store_bad. */
epac_status_t epac_drive_param_save(epac_drive_t *d, epac_store_report_t *rep);

/** ParamLoad: read the store's record and put it in force, all or nothing,
 *  as at init; only in SWITCH_ON_DISABLED with no stage open (else
 *  EPAC_ERR_STATE, reported as REFUSED_IN_STATE).  EPAC_OK (store_bad cleared);
 *  EPAC_ERR_STATE; EPAC_ERR_EMPTY (nothing stored: nothing changes); the
 *  HAL's read status; or the record's problem (epac_param_record_apply:
 *  the settings in force stay, store_bad is set).  rep (may be NULL) gets
 *  the outcome. */
epac_status_t epac_drive_param_load(epac_drive_t *d, epac_store_report_t *rep);

/** In the robust mode, copy its estimates (θ̂, their box, the bristle
 *  force's bound: epac_robust_estimates_t) into *e and return true; in every
 *  other mode return false, *e untouched.  Read-only. */
bool epac_drive_estimates(const epac_drive_t *d, epac_robust_estimates_t *e);

/** The read-only status snapshot, the link's counters (rx, tx_*) 0. */
void epac_drive_status(const epac_drive_t *d, epac_drive_status_t *st);

/* Read-only accessors: what the protocol's frames carry besides the
 * control sample. */

/** The drive state now. */
epac_drive_state_t epac_drive_state(const epac_drive_t *d);

/** The cause of FAULT, or of the stop under way (NONE otherwise). */
epac_fault_t epac_drive_fault(const epac_drive_t *d);

/** The CAN node id in force (1..62). */
uint8_t epac_drive_node_id(const epac_drive_t *d);

/** The SetVelocity watchdog is on (watchdog_ms > 0). */
bool epac_drive_watchdog_on(const epac_drive_t *d);

/** The settings in force are not the stored ones (see
 *  epac_drive_status_t.store_bad). */
bool epac_drive_store_bad(const epac_drive_t *d);

/** The port's status as the last heartbeat tick polled it; the pointer
 *  stays valid as long as the drive, its contents until the next tick. */
const epac_port_status_t *epac_drive_port(const epac_drive_t *d);

/** What the load at init found (epac_drive_init). */
const epac_store_report_t *epac_drive_store_boot(const epac_drive_t *d);

/** The control sample of the last tick (the snapshot's v, v_d, u, α̂, ẑ,
 *  e_o, the position, state, fault and flags; what telemetry packs). */
void epac_drive_sample(const epac_drive_t *d, epac_drive_sample_t *s);

/** The settings in force (compensator and drive). */
void epac_drive_settings(const epac_drive_t *d, epac_settings_t *s);

/** Name of a state / fault / store result (the DBC's names; for logs and tools). */
const char *epac_drive_state_str(epac_drive_state_t s);
const char *epac_drive_fault_str(epac_fault_t f);
const char *epac_drive_store_result_str(epac_store_result_t r);

#endif /* EPAC_DRIVE_H */
