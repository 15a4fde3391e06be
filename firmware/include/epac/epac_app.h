/*
 * epac_app.h - the application layer: one control tick that talks to the
 * world only through the HAL (firmware/include/epac/epac_hal.h):
 *
 *   read the encoder (velocity, count) -> position, travel check ->
 *   set-point in use (epac_setpoint.h) -> compensator step -> motor force.
 *
 * The port calls epac_app_tick() (through the drive) from its control-rate
 * timer.  The set-point (v_d, v̇_d) comes from whoever drives the
 * application (the SIL harness, the CAN drive) and is shaped by
 * epac_setpoint.h: a first-order hold between set-points for at most 0.1 s,
 * v_max, a_max, stop ramps; an Enable starts from the measured velocity.
 *
 * Position: the encoder's count (epac_hal_encoder_count), extended past its
 * 32 bits by the differences of successive reads, times the board's
 * resolution enc_res.  Travel limits (epac_app_set_travel): while enabled,
 * when the axis at its measured velocity could no longer stop inside
 * [pos_min, pos_max] at the braking deceleration a_b (v^2 / (2 a_b) plus a
 * margin for the loop's lag), a stop ramp at a_b starts in that very tick
 * and the tick reports EPAC_APP_EV_TRAVEL (the drive stops and faults).
 *
 * The force mode (EPAC_MODE_FORCE): the force set-point f_d
 * (epac_app_set_force) is the force, within the force limit; the set-point
 * in use is 0 m/s while it drives.  The force set-point in use moves
 * toward f_d by at most the rate that came with it a tick (0: at once): a
 * ramp the master asks for is run by the drive at its own ticks, whatever
 * its frames' timing (a force streamed frame by frame steps at each late
 * or early frame, and the steps ring a stiff axis's bristles).  At |v| >=
 * v_max (when set) the set-point in use is 0 where it would push the axis
 * further out (the speed limit of ODrive's torque mode; the sample's
 * setpoint_limited), so a master slow to see a break-away does not run
 * the axis into its overspeed fault.  The travel check then takes the
 * velocity the force could add before the brake takes over (f/m over
 * EPAC_APP_FORCE_LEAD_PERIODS periods, no credit for friction or for a
 * force that points the other way), and a stop ramp is tracked by the PI
 * law (epac_pi.h) instead.  Enable, disable and a stop ramp set f_d to 0.
 */
#ifndef EPAC_APP_H
#define EPAC_APP_H

#include <stdbool.h>
#include <stdint.h>
#include "epac/epac_compensator.h"
#include "epac/epac_setpoint.h"

/** Diagnostic counters of the application layer: 0 at epac_app_init, kept
 *  through epac_app_rebuild (they count since the start, not since the
 *  last parameter write). */
typedef struct {
    uint32_t ticks;           /**< ticks run */
    uint32_t sensor_faults;   /**< encoder reads that failed or were not finite */
    uint32_t actuator_faults; /**< force commands the port refused */
    uint32_t comp_faults;     /**< compensator steps that returned an error */
    uint32_t overspeed;       /**< ticks with |v| > EPAC_OVERSPEED_FACTOR v_max */
    uint32_t exec_us_max;     /**< longest tick, measured with the HAL clock [us] */
    uint32_t travel_stops;    /**< stop ramps a travel limit started */
} epac_app_counters_t;

/** Events of the last tick (epac_app_t.events). */
#define EPAC_APP_EV_TRAVEL 0x01u  /**< a travel limit started a stop ramp */

/** Periods over which the force mode's travel check lets the force
 *  accelerate the axis before the brake takes over: the period the force is
 *  applied for and the one in which the next tick sees its effect. */
#define EPAC_APP_FORCE_LEAD_PERIODS 2.0f

/** Travel limits in force (epac_app_set_travel). */
typedef struct {
    bool on;                  /**< limits set (pos_min < pos_max) */
    float pos_min_m;          /**< low end [m] */
    float pos_max_m;          /**< high end [m] */
    float a_brake_m_per_s2;   /**< braking deceleration a_b [m/s^2], > 0 when on */
} epac_app_travel_t;

typedef struct {
    epac_config_f32_t cfg;        /**< the config in force: validated, with the
                                       port's force limit applied */
    epac_compensator_f32_t comp;  /**< the compensator */
    epac_setpoint_f32_t sp;       /**< the set-point in use */
    epac_app_travel_t travel;     /**< travel limits */
    float vd_used_m_per_s;        /**< v_d the last tick used [m/s] */
    float vd_dot_used_m_per_s2;   /**< v̇_d the last tick used [m/s^2] */
    float fd_n;                   /**< the force mode's set-point f_d [N] as sent
                                       (before the limit; 0 after every enable,
                                       disable and stop) */
    float fd_rate_n_per_s;        /**< the most the set-point in use moves
                                       toward it a second [N/s], 0 = at once
                                       (0 likewise) */
    float fd_used_n;              /**< the force set-point the last tick used
                                       [N] (the ramp's, before the limit) */
    bool enabled;                 /**< force is 0 N unless enabled */
    float v_meas_m_per_s;         /**< last measured velocity [m/s] */
    float u_n;                    /**< force commanded at the last tick [N] */
    bool pos_valid;               /**< the port gives counts: the position is known */
    uint32_t count_last;          /**< the last count read [counts, mod 2^32] */
    int64_t pos_counts;           /**< position [counts], the port's count extended */
    float enc_res_m;              /**< encoder resolution [m/count] */
    uint8_t events;               /**< EPAC_APP_EV_* of the last tick */
    epac_status_t last_status;    /**< status of the last tick */
    epac_app_counters_t counters; /**< diagnostics */
} epac_app_t;

/** Validate cfg, combine its force limit with the port's
 *  (epac_hal_motor_force_limit_n: the smaller one applies), resolve
 *  rob_vel_avg 2 (auto) from epac_hal_encoder_velocity_is_mean, build the
 *  compensator.  The application starts disabled.  All or nothing: on any
 *  refusal app is left exactly as it was.  The position starts unknown
 *  (the first count read is its origin), a_max 0, no travel limits, the
 *  default resolution.  EPAC_ERR_PORT (*bad_param =
 *  force_max) when the port's limit is one the drive cannot use
 *  (epac_app_port_limit_usable); else validation's status. */
epac_status_t epac_app_init(epac_app_t *app, const epac_config_f32_t *cfg,
                            epac_param_id_t *bad_param);

/** As epac_app_init, but the position, the measured velocity, the
 *  motion settings (epac_app_set_motion) and the counters are kept: a
 *  parameter written while disabled did not move the axis, and a fault
 *  counted before it stays counted. */
epac_status_t epac_app_rebuild(epac_app_t *app, const epac_config_f32_t *cfg,
                               epac_param_id_t *bad_param);

/** A port force limit the application can combine with its own: INFINITY
 *  (the port has none) or a value inside force_max's range. */
bool epac_app_port_limit_usable(float limit_n);

/** The drive's motion settings: the set-point's acceleration limit a_max
 *  (0 = none), the encoder's resolution enc_res (> 0) and the travel limits
 *  (travel.on false = none).  Validated by the caller. */
void epac_app_set_motion(epac_app_t *app, float a_max_m_per_s2, float enc_res_m,
                         const epac_app_travel_t *travel);

/** Set the desired velocity and acceleration used from the next tick on.
 *  Refused, the old ones kept: non-finite values (EPAC_ERR_NOT_FINITE);
 *  |vd| > v_max when the limit is on, or, with travel limits and a known
 *  position, a v_d that points further out than the axis could stop
 *  inside the travel from (EPAC_ERR_RANGE). */
epac_status_t epac_app_set_setpoint(epac_app_t *app, float vd_m_per_s,
                                    float vd_dot_m_per_s2);

/** The force mode's force set-point f_d [N] and the rate [N/s] at which
 *  the set-point in use goes to it (0: at once), from the next tick on;
 *  the force is the set-point in use clipped to the force limit.  Refused,
 *  the old one kept: EPAC_ERR_STATE outside EPAC_MODE_FORCE;
 *  EPAC_ERR_NOT_FINITE (either); EPAC_ERR_RANGE for a negative rate and,
 *  with travel limits and a known position, for a force f_d under which
 *  the axis at its measured velocity could no longer stop inside the
 *  travel (the tick's check, epac_app.h). */
epac_status_t epac_app_set_force(epac_app_t *app, float f_n, float f_rate_n_per_s);

/** Enable (resets the estimator and starts the set-point in use from the
 *  measured velocity) or disable (force 0 N at once); either way the force
 *  set-point f_d is 0. */
void epac_app_enable(epac_app_t *app, bool enable);

/** Start a stop ramp from the measured velocity to 0 at a_m_per_s2 (> 0);
 *  the master's set-points are ignored from now on until the next Enable
 *  (f_d is 0). */
void epac_app_stop(epac_app_t *app, float a_m_per_s2);

/** The position [m] (0 while the port gives no counts). */
float epac_app_position_m(const epac_app_t *app);

/** The compensator, read-only: its outputs (epac_compensator_output), its
 *  estimates (epac_compensator_estimates) and counters, for a caller that
 *  runs the application without the drive (sil/sil_mc.c). */
const epac_compensator_f32_t *epac_app_compensator(const epac_app_t *app);

/**
 * One control period: encoder velocity and count from the HAL, position,
 * the travel check, the set-point in use, compensator step with the nominal
 * period, force to the HAL.  Disabled, or on any fault, it commands 0 N and
 * counts the fault; it never skips the force command.  Enabled with the
 * velocity limit on and |v| > EPAC_OVERSPEED_FACTOR v_max it commands 0 N
 * and returns EPAC_ERR_OVERSPEED (the drive faults on it).  events tells
 * what else happened (EPAC_APP_EV_TRAVEL).
 */
epac_status_t epac_app_tick(epac_app_t *app);

#endif /* EPAC_APP_H */
