/*
 * f405_port.h - the state of the STM32F405 port (one instance, f405_port)
 * and what main and the tick use besides the HAL contract.
 */
#ifndef F405_PORT_H
#define F405_PORT_H

#include <stdbool.h>
#include <stdint.h>
#include "f405_board.h"

typedef enum {
    F405_INIT_OK = 0,
    F405_INIT_DAC_CONFIG = 1,      /**< the amplifier scaling does not fit the DAC */
    F405_INIT_ENCODER_CONFIG = 2,  /**< encoder parameters refused */
    F405_INIT_CAN = 3,             /**< bxCAN did not enter/leave init (no bus, no model) */
    F405_INIT_DRIVE = 4,           /**< the drive refused its config */
    F405_INIT_TICK = 5,            /**< no whole-microsecond tick period */
} f405_init_error_t;

/** Tick statistics (written in the tick interrupt). */
typedef struct {
    uint32_t ticks;                /**< tick interrupts run */
    uint32_t overruns;             /**< ticks still running when the next began */
    uint32_t exec_us_max;          /**< longest tick [us] */
    uint32_t exec_us_last;         /**< last tick [us] */
} f405_tick_stats_t;

typedef struct {
    f405_board_config_t cfg;       /**< board parameters in force */
    f405_clock_status_t clock;     /**< what the clock tree came up with */
    f405_dac_t dac;                /**< force -> code */
    f405_enc_t enc;                /**< counts -> velocity */
    float force_applied_n;         /**< force of the last DAC code [N] */
    uint32_t amp_switches;         /**< epac_hal_motor_enable calls (the drive's) */
    uint32_t force_clips;          /**< commands clipped to the force limit */
    f405_init_error_t init_error;  /**< first init problem, F405_INIT_OK if none */
    f405_tick_stats_t tick;        /**< tick statistics */
    f405_dac_config_t dac_base;    /**< the DAC's reference and force cap before
                                        the board settings' scale and offset */
    bool enc_reversed;             /**< the board's enc_dir is -1 */
} f405_port_t;

extern f405_port_t f405_port;

/** epac_hal_init with a given board config and receive ring (epac_hal_init
 *  uses the defaults and f405_can_rx). */
epac_status_t f405_port_init(const f405_board_config_t *cfg, f405_can_ring_t *can_rx);

/** The CAN receive ring: storage the image's main owns, like the drive. */
extern f405_can_ring_t f405_can_rx;

#endif /* F405_PORT_H */
