/*
 * epac_port_template.c - the starting point of a new port.  Copy it to
 * hal/<board>/, fill in each function with the board's drivers, and call
 * epac_node_tick() from a timer interrupt at the control rate (see
 * port_main and port_tick_isr at the end).  It compiles as it is (and the
 * build checks that it does) so that the contract in epac_hal.h and this
 * template can never drift apart.
 *
 * What each function must do is written in epac_hal.h; the notes here say
 * where the usual pitfalls are.
 */
#include <math.h>
#include <stddef.h>
#include "epac/epac_hal.h"
#include "epac/epac_node.h"

epac_status_t epac_hal_init(void)
{
    /* Clocks, the encoder timer in quadrature mode, the PWM/current loop of
     * the motor driver (force = motor constant x current), a free-running
     * microsecond timer, the CAN peripheral at its bit rate. */
    return EPAC_OK;
}

epac_status_t epac_hal_encoder_velocity(float *v_m_per_s)
{
    /* Velocity in m/s: counts differenced over the control period times the
     * resolution in m/count (or a period-measurement estimate at low speed).
     * Return EPAC_ERR_SENSOR on an encoder fault (lost index, wire break). */
    if (v_m_per_s == NULL) {
        return EPAC_ERR_SENSOR;
    }
    *v_m_per_s = 0.0f;
    return EPAC_OK;
}

bool epac_hal_encoder_velocity_is_mean(void)
{
    /* true for an incremental encoder read as a count difference per
     * period; false for a velocity sampled at the tick */
    return true;
}

epac_status_t epac_hal_encoder_count(int32_t *count)
{
    /* the encoder timer's counter, negated when the board's enc_dir is -1;
     * a port without a count returns EPAC_ERR_UNSUPPORTED (no position,
     * no travel limits) */
    *count = 0;
    return EPAC_OK;
}

epac_status_t epac_hal_board_configure(const epac_board_config_t *board, epac_param_id_t *bad_param)
{
    /* take the encoder's resolution and direction, the amplifier's scale,
     * zero-force output and enable polarity; refuse (EPAC_ERR_RANGE, naming
     * the setting) what the hardware cannot do, changing nothing */
    (void)board;
    if (bad_param != NULL) {
        *bad_param = EPAC_PARAM_NONE;
    }
    return EPAC_OK;
}

epac_status_t epac_hal_motor_force(float force_n)
{
    /* Convert N to the current set-point, clip to the driver's limit, and
     * refuse (EPAC_ERR_ACTUATOR) when the power stage reports a fault. */
    (void)force_n;
    return EPAC_OK;
}

epac_status_t epac_hal_motor_enable(bool enable)
{
    /* The amplifier's enable line: the drive switches it on when it enters
     * OperationEnabled and off when it leaves.  The line must also be off
     * in hardware whenever the MCU is not running this code (reset, lock-up):
     * a pull-down, and every fault handler drops it first.  Return
     * EPAC_ERR_ACTUATOR if the stage reports a fault instead of coming on. */
    (void)enable;
    return EPAC_OK;
}

void epac_hal_port_status(epac_port_status_t *st)
{
    /* What the port knows about itself: the CAN controller's error counters
     * and bus-off entries, frames its receive FIFO or buffer lost, control
     * periods the tick missed, the clock it came up on.  Counters since
     * start; the drive polls this at each heartbeat. */
    *st = (epac_port_status_t){.clock = EPAC_CLOCK_CRYSTAL};
}

epac_status_t epac_hal_param_store_read(uint8_t *buf, size_t cap, size_t *len)
{
    /* The record last written, as it is (the drive checks its CRC): from a
     * flash sector, an EEPROM, a file.  EPAC_ERR_EMPTY when none was ever
     * written; EPAC_ERR_UNSUPPORTED when the board keeps no parameters. */
    (void)buf;
    (void)cap;
    *len = 0u;
    return EPAC_ERR_UNSUPPORTED;
}

epac_status_t epac_hal_param_store_write(const uint8_t *rec, size_t len)
{
    /* Store the record so that the next read returns it; refuse
     * (EPAC_ERR_STATE) while the power stage is on.  Flash: erase when it
     * does not fit, program, read back; keep the watchdog fed while the
     * flash is busy (the drive calls this only while disabled). */
    (void)rec;
    (void)len;
    return EPAC_ERR_UNSUPPORTED;
}

float epac_hal_motor_force_limit_n(void)
{
    /* Peak force the actuator can produce: motor constant x peak current. */
    return INFINITY;
}

uint32_t epac_hal_time_us(void)
{
    /* A 32-bit free-running microsecond counter (wraps after ~71 min). */
    return 0u;
}

epac_status_t epac_hal_can_send(const epac_can_frame_t *frame)
{
    /* Put the frame in a free transmit mailbox; never wait for one. */
    (void)frame;
    return EPAC_ERR_BUSY;
}

epac_status_t epac_hal_can_receive(epac_can_frame_t *frame)
{
    /* Pop one frame from the receive FIFO filled by the CAN interrupt. */
    (void)frame;
    return EPAC_ERR_EMPTY;
}

_Noreturn void epac_hal_assert_failed(const char *file, int line)
{
    /* Switch the power stage off first, then record file/line where a
     * debugger or the next boot can find them, and halt. */
    (void)file;
    (void)line;
    for (;;) {
    }
}

/* ---- how a port starts the core (epac_hal.h, "Who calls what") -------------- */

/* the caller owns the instance: the drive, its protocol and its transmit
 * queue (epac_node.h) */
static epac_node_t port_node;

/* The control-rate timer interrupt: the one entry point of the core. */
void port_tick_isr(void);
void port_tick_isr(void)
{
    (void)epac_node_tick(&port_node);
}

/* From the reset handler, after the C run-time is set up.  epac_node_init
 * starts the drive with the defaults, which it replaces with what the
 * parameter store holds (all or nothing; see epac_drive.h and epac_node.h). */
int port_main(void);
int port_main(void)
{
    if (epac_hal_init() != EPAC_OK) {
        return 1;   /* stay safe: the force output was never enabled */
    }
    epac_config_f32_t cfg;
    epac_drive_config_t dcfg;
    epac_config_default_f32(&cfg);        /* or the board's stored parameters */
    epac_drive_config_default(&dcfg);
    if (epac_node_init(&port_node, &cfg, &dcfg, NULL) != EPAC_OK) {
        return 1;
    }
    /* start the control-rate timer here; its interrupt calls port_tick_isr */
    return 0;
}
