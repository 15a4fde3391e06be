/*
 * epac_hal.h - the port contract: the only door between the portable firmware
 * and the world.  A port (an MCU board, the host SIL, a unit-test fake;
 * hal/ holds the ports) implements the functions below; what the core
 * provides for the port to call is epac/epac_node.h (the node: the drive of
 * epac/epac_drive.h with its CAN protocol and transmit queue).
 *
 * Who calls what, and in which context:
 *  - The port's start-up code (main) calls epac_hal_init() once, itself,
 *    before anything else: its own bring-up (clocks, encoder, force output
 *    held at 0 N, the microsecond clock, CAN).  Then epac_node_init() once,
 *    then it starts the control-rate timer.
 *  - The timer interrupt calls epac_node_tick() once per control period:
 *    the one entry point of the core.  Every function below except
 *    epac_hal_init() is called from inside it (tick context; epac_node_init
 *    calls some of them too) and must not block, except the parameter
 *    store's, which the drive calls only while the power stage is off; the
 *    core is not reentrant, so nothing else may call into it while a tick
 *    runs.
 *  - The port never reads the drive's state: the drive tells it what it
 *    needs (epac_hal_motor_enable), and polls what it reports
 *    (epac_hal_port_status).
 *  - Other interrupts (a CAN receive FIFO, a UART) only move data into the
 *    port's own buffers; epac_hal_can_receive() hands it over in tick
 *    context.  epac_hal_assert_failed() may be called from any context.
 */
#ifndef EPAC_HAL_H
#define EPAC_HAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "epac/epac_config.h"   /* epac_hal_assert_failed, which a port implements */
#include "epac/epac_params.h"
#include "epac/epac_status.h"

/** A classic CAN 2.0 frame as the port hands it over. */
typedef struct {
    uint32_t id;            /**< 11-bit (or 29-bit with EPAC_CAN_FLAG_EXT) id */
    uint8_t dlc;            /**< data length 0..8 */
    uint8_t flags;          /**< EPAC_CAN_FLAG_* */
    uint8_t data[8];        /**< payload; bytes past dlc are 0 */
} epac_can_frame_t;

#define EPAC_CAN_FLAG_EXT 0x01u /**< 29-bit identifier */
#define EPAC_CAN_FLAG_RTR 0x02u /**< remote request */
#define EPAC_CAN_FLAG_ERR 0x04u /**< error frame */

/* ==== What a port implements ============================================ */

/** Bring up the encoder, the motor driver (force output at 0 N), the clock
 *  and the CAN controller.  Called once by the port itself, before
 *  epac_node_init() (which already reads the force limit below). */
epac_status_t epac_hal_init(void);

/** Latest encoder velocity [m/s] of the moving mass (positive in the
 *  direction of positive force).  EPAC_ERR_SENSOR when no valid reading. */
epac_status_t epac_hal_encoder_velocity(float *v_m_per_s);

/** What epac_hal_encoder_velocity returns: true when it is the mean over
 *  the last control period (a count difference: position change / dt, which
 *  describes the velocity half a period ago), false when it is a sample at
 *  the tick (a velocity sensor, an observer in the drive electronics).  A
 *  property of the port, constant; the robust mode corrects the mean's lag
 *  when rob_vel_avg is 2 (auto, the default) and this says true. */
bool epac_hal_encoder_velocity_is_mean(void);

/** The encoder's count [counts], positive in the direction of positive
 *  force (the port applies the board's enc_dir), wrapping modulo 2^32: the
 *  drive keeps the axis position from the differences of successive reads
 *  (an integer count times enc_res, so that it never drifts as a sum of
 *  velocities would).  Read once per tick, after epac_hal_encoder_velocity.
 *  EPAC_ERR_UNSUPPORTED when the port has no count (the drive then has no
 *  position and refuses travel limits); EPAC_ERR_SENSOR when the read
 *  failed. */
epac_status_t epac_hal_encoder_count(int32_t *count);

/** Put the board's own settings in force (epac_board_config_t, validated
 *  against their ranges by the drive): the encoder's resolution and
 *  direction, the amplifier's scale, zero-force output and enable polarity.
 *  Called by the drive at init and after a board setting was written or
 *  loaded, only while the power stage is off; the port's force limit
 *  (epac_hal_motor_force_limit_n) may change with it, and the drive reads
 *  it again afterwards.  EPAC_OK once in force; EPAC_ERR_RANGE when the
 *  port cannot use them (an output range that cannot reach its force
 *  limit), *bad_param (not NULL) naming the setting, or NONE: nothing
 *  changed. */
epac_status_t epac_hal_board_configure(const epac_board_config_t *board,
                                       epac_param_id_t *bad_param);

/** Command the motor force [N] until the next call.  The port clips to its
 *  own limit (epac_hal_motor_force_limit_n); EPAC_ERR_ACTUATOR when the
 *  driver refuses (fault, not powered). */
epac_status_t epac_hal_motor_force(float force_n);

/** The largest |force| [N] the actuator can apply; INFINITY when the port
 *  has no limit (the paper's idealised actuator in the SIL). */
float epac_hal_motor_force_limit_n(void);

/** Switch the power stage (the amplifier's enable) on or off.  The drive
 *  calls it with true when it enters OperationEnabled (the force is 0 N
 *  then; the first control output follows in the same tick) and with false
 *  when it leaves (after it commanded 0 N), and once with false from
 *  epac_drive_init.  EPAC_ERR_ACTUATOR when the stage refuses to switch on
 *  (the drive then faults, Actuator, and switches it off again); a port
 *  without an enable line returns EPAC_OK. */
epac_status_t epac_hal_motor_enable(bool enable);

/** Monotonic microsecond clock; wraps modulo 2^32 (use differences). */
uint32_t epac_hal_time_us(void);

/** Queue a CAN frame for transmission without blocking.  EPAC_ERR_BUSY when
 *  the transmit mailbox/queue is full (the frame is not sent). */
epac_status_t epac_hal_can_send(const epac_can_frame_t *frame);

/** Take one received CAN frame without blocking.  EPAC_ERR_EMPTY when none
 *  is pending. */
epac_status_t epac_hal_can_receive(epac_can_frame_t *frame);

/** What the port runs on (PortStatus ClockSource). */
typedef enum {
    EPAC_CLOCK_CRYSTAL = 0,       /**< the intended clock (crystal and PLL; the host's in the SIL) */
    EPAC_CLOCK_INTERNAL_PLL = 1,  /**< fallback: the internal RC oscillator and the PLL */
    EPAC_CLOCK_INTERNAL = 2,      /**< fallback: the internal RC oscillator alone */
} epac_clock_source_t;

/** The port's own health, as it stands now (PortStatus).  Counters count
 *  since start and never go back. */
typedef struct {
    uint8_t can_tec;              /**< CAN transmit error counter */
    uint8_t can_rec;              /**< CAN receive error counter */
    bool can_error_passive;       /**< an error counter is above 127 */
    bool can_bus_off;             /**< the controller is bus-off now */
    uint32_t can_bus_off_count;   /**< entries into bus-off */
    uint32_t can_rx_overflow;     /**< received frames lost (controller FIFO and the
                                       port's receive buffer) */
    uint32_t tick_overruns;       /**< control periods the tick started late or missed */
    epac_clock_source_t clock;    /**< the clock the port came up on */
} epac_port_status_t;

/** Fill *st with the port's status now.  The drive polls it in each tick
 *  that sends a heartbeat and on a PortStatusQuery. */
void epac_hal_port_status(epac_port_status_t *st);

/** The parameter store: one record, its bytes as epac/epac_pstore.h lays
 *  them out.  Read: the record last written, up to cap bytes, into buf
 *  (EPAC_OK, *len set; the drive checks its CRC and contents, so a port
 *  hands over a damaged record as it is); EPAC_ERR_EMPTY when none was
 *  ever written (a fresh or erased store); EPAC_ERR_UNSUPPORTED when the
 *  port has no store; EPAC_ERR_INPUT when it cannot be read.  Called by
 *  epac_drive_init and on a ParamLoad. */
epac_status_t epac_hal_param_store_read(uint8_t *buf, size_t cap, size_t *len);

/** Write a record of len bytes (a multiple of 4) so that the next read
 *  returns it: EPAC_OK once written and read back; EPAC_ERR_STATE when
 *  the port refuses (its power stage is on); EPAC_ERR_UNSUPPORTED without a
 *  store; EPAC_ERR_INPUT when writing failed.  The drive calls it on a
 *  ParamSave, only while disabled (0 N, power stage off); it may block
 *  (a flash erase takes up to ~0.5 s), and the port keeps its watchdog
 *  fed meanwhile. */
epac_status_t epac_hal_param_store_write(const uint8_t *rec, size_t len);

/* epac_hal_assert_failed(file, line), which a port also implements, is
 * declared with the assertion macro in epac/epac_config.h: a firmware
 * assertion failed (a programmer bug, see EPAC_ASSERT); the port puts the
 * actuator in its safe state (force off) and stops; it must not return.
 *
 * What the core provides to the port, the node, is epac/epac_node.h
 * (epac_node_init once after epac_hal_init, epac_node_tick from the
 * control-rate timer interrupt); hal/template/epac_port_template.c shows
 * the calls in order. */

#endif /* EPAC_HAL_H */
