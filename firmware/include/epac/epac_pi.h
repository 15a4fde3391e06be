/*
 * epac_pi.h - the PI velocity loop (mode EPAC_MODE_PI): the baseline that
 * motor drives ship (a PI velocity controller with acceleration
 * feed-forward), with no friction model at all:
 *
 *   u = m (v̇_d - k ṽ - k_i ∫ ṽ dt),   ṽ = v - v_d,
 *
 * m the configured (model) mass [kg], k [1/s] the paper's velocity gain,
 * k_i [1/s^2] the parameter `ki`.  Friction is a disturbance the integral
 * absorbs; the model's friction parameters are not used.
 *
 * Discretization (dt the elapsed period, the force held over it):
 * - ṽ compares like with like: with a velocity that is a sample at the tick
 *   (vel_avg false) ṽ = v - v_d; with the mean over the last period (an
 *   encoder's count difference, vel_avg true: it describes the velocity
 *   half a period ago) ṽ = v - (v_d - v̇_d dt/2), the set-point at the
 *   middle of that period;
 * - the integral is a backward-Euler sum, I(n) = I(n-1) + ṽ(n) dt, so that
 *   the force of this period already uses this sample's error;
 * - anti-windup at the force limit (conditional integration and a clamp):
 *   the step is told whether the force it commanded last was clipped and on
 *   which side; while it was, an error that would push the integral further
 *   into that side is not integrated; and with a limit, |m k_i I| never
 *   exceeds force_max (the integral alone can never ask for more than the
 *   actuator gives, so it unwinds within one period of the error's sign
 *   change).  Enable resets I to 0 (epac_pi_reset_f32).
 *
 * Stability of the sampled loop (plant mass = m, no delay): with a = k dt
 * and b = k_i dt^2 the error obeys e(n+1) = (2 - a - b) e(n) - (1 - a) e(n-1),
 * stable (Jury) for 0 < a < 2, b > 0 and b < 4 - 2a; validation enforces
 * a <= 1 (every mode) and b < 4 - 2a (names ki).  The default k_i is the
 * rule of `epac-gains pi`: phase margin 45° at k = 100 1/s, dt = 1 ms, with
 * the delay of the zero-order hold and of an encoder's mean velocity (T_d =
 * dt): k_i = 9794 1/s^2 (epac_defaults.h).
 */
#ifndef EPAC_PI_H
#define EPAC_PI_H

#include <stdbool.h>
#include <stdint.h>
#include "epac/epac_params.h"

/** One sample in. */
typedef struct {
    float v_m_per_s;        /**< measured velocity [m/s] (a sample, or the mean
                                 over the last period: vel_avg) */
    float vd_m_per_s;       /**< desired velocity v_d at the tick [m/s] */
    float vd_dot_m_per_s2;  /**< desired acceleration v̇_d [m/s^2] */
    float dt_s;             /**< time since the previous step [s], > 0 */
    int8_t clipped_dir;     /**< the force commanded last was clipped at
                                 +limit (+1), -limit (-1), or not (0) */
} epac_pi_in_f32_t;

/** Diagnostics; kept by reset, cleared by init. */
typedef struct {
    uint32_t held;          /**< steps whose integration was held (anti-windup) */
    uint32_t clamped;       /**< steps whose integral met |m k_i I| = force_max */
} epac_pi_counters_t;

typedef struct {
    /* coefficients (init) */
    float m_kg;             /**< model mass m [kg] */
    float k_per_s;          /**< k [1/s] */
    float ki_per_s2;        /**< k_i [1/s^2] */
    float i_max_m;          /**< bound of |I| from the force limit, force_max /
                                 (m k_i) [m]; 0 = no bound */
    bool vel_avg;           /**< the measured velocity is the period's mean */
    /* state (reset) */
    float i_m;              /**< I = ∫ ṽ dt [m] */
    float vtilde_m_per_s;   /**< ṽ of the last step [m/s] */
    epac_pi_counters_t counters; /**< diagnostics */
} epac_pi_f32_t;

/** Coefficients from a validated config (epac_config_validate_f32: mass,
 *  k, ki, force limit, rob_vel_avg resolved to 0 or 1), then reset. */
void epac_pi_init_f32(epac_pi_f32_t *S, const epac_config_f32_t *cfg);

/** Integral back to 0 (Enable); coefficients and counters kept. */
void epac_pi_reset_f32(epac_pi_f32_t *S);

/** One period: ṽ (mid-period set-point for a mean velocity), the integral
 *  with anti-windup, and the force before any limit, u = m (v̇_d - k ṽ -
 *  k_i I) [N].  The caller validated the inputs (finite, dt > 0) and clips
 *  the force (epac_compensator_step_f32). */
float epac_pi_step_f32(epac_pi_f32_t *S, const epac_pi_in_f32_t *in);

#endif /* EPAC_PI_H */
