/*
 * epac_app.h - the application layer: one control tick that talks to the
 * world only through the HAL (hal/epac_hal.h):
 *
 *   read the encoder velocity -> compensator step -> command the motor force.
 *
 * The port calls epac_app_tick() from its control-rate timer.  The set-point
 * (v_d, v̇_d) comes from whoever drives the application (the SIL harness, the
 * CAN drive).  Between set-points the tick extends v_d along v̇_d
 * (first-order hold): v_d(t) = v_d + v̇_d (t - t_set) for at most 0.1 s,
 * then v_d holds; a master that streams at 100 Hz still gives the 1 kHz
 * loop a smooth trajectory, and a new set-point every tick is used as it is.
 */
#ifndef EPAC_APP_H
#define EPAC_APP_H

#include <stdbool.h>
#include <stdint.h>
#include "epac/epac_compensator.h"

/** Diagnostic counters of the application layer. */
typedef struct {
    uint32_t ticks;           /**< ticks run */
    uint32_t sensor_faults;   /**< encoder reads that failed or were not finite */
    uint32_t actuator_faults; /**< force commands the port refused */
    uint32_t comp_faults;     /**< compensator steps that returned an error */
    uint32_t overspeed;       /**< ticks with |v| > EPAC_OVERSPEED_FACTOR v_max */
    uint32_t exec_us_max;     /**< longest tick, measured with the HAL clock [us] */
} epac_app_counters_t;

typedef struct {
    epac_config_f32_t cfg;        /**< the config in force: validated, with the
                                       port's force limit applied */
    epac_compensator_f32_t comp;  /**< the compensator */
    float vd_m_per_s;             /**< set-point v_d [m/s] */
    float vd_dot_m_per_s2;        /**< set-point v̇_d [m/s^2] */
    uint32_t setpoint_age;        /**< ticks since the set-point was set */
    float vd_used_m_per_s;        /**< v_d the last tick used (after the hold) [m/s] */
    bool enabled;                 /**< force is 0 N unless enabled */
    float v_meas_m_per_s;         /**< last measured velocity [m/s] */
    float u_n;                    /**< force commanded at the last tick [N] */
    epac_status_t last_status;    /**< status of the last tick */
    epac_app_counters_t counters; /**< diagnostics */
} epac_app_t;

/** Validate cfg, combine its force limit with the port's
 *  (epac_hal_motor_force_limit_n: the smaller one applies), resolve
 *  rob_vel_avg 2 (auto) from epac_hal_encoder_velocity_is_mean, build the
 *  compensator.  The application starts disabled.  All or nothing: on any
 *  refusal app is left exactly as it was.  EPAC_ERR_PORT (*bad_param =
 *  force_max) when the port's limit is one the drive cannot use
 *  (epac_app_port_limit_usable); else validation's status. */
epac_status_t epac_app_init(epac_app_t *app, const epac_config_f32_t *cfg,
                            epac_param_id_t *bad_param);

/** A port force limit the application can combine with its own: INFINITY
 *  (the port has none) or a value inside force_max's range. */
bool epac_app_port_limit_usable(float limit_n);

/** Set the desired velocity and acceleration used from the next tick on.
 *  Refused, the old ones kept: non-finite values (EPAC_ERR_NOT_FINITE) and
 *  |vd| > v_max when the limit is on (EPAC_ERR_RANGE). */
epac_status_t epac_app_set_setpoint(epac_app_t *app, float vd_m_per_s,
                                    float vd_dot_m_per_s2);

/** Enable (resets the estimator first) or disable (force 0 N at once). */
void epac_app_enable(epac_app_t *app, bool enable);

/**
 * One control period: encoder velocity from the HAL, compensator step with
 * the nominal period, force to the HAL.  Disabled, or on any fault, it
 * commands 0 N and counts the fault; it never skips the force command.
 * Enabled with the velocity limit on and |v| > EPAC_OVERSPEED_FACTOR v_max
 * it commands 0 N and returns EPAC_ERR_OVERSPEED (the drive faults on it).
 */
epac_status_t epac_app_tick(epac_app_t *app);

#endif /* EPAC_APP_H */
