/*
 * epac_setpoint.h - the set-point in use: what the control law is asked to
 * track, shaped from the master's set-points so that it can never run away.
 *
 * The master sends (v_d, v̇_d) pairs at its own rate (epac_setpoint_set).
 * Each control period epac_setpoint_step forms the set-point in use:
 *
 *  1. hold: between set-points v_d is extended along v̇_d (first-order hold)
 *     for at most hold_max_s (0.1 s, the default watchdog period); after
 *     that v_d holds and the feed-forward acceleration is 0 (the hold no
 *     longer moves it);
 *  2. velocity limit: |v_d| <= v_max (when v_max > 0), and at the limit the
 *     acceleration that points further out is 0;
 *  3. acceleration limit: v_d in use moves by at most a_max dt per period
 *     (when a_max > 0), with v̇_d in use the slope it actually takes, and
 *     |v̇_d| <= a_max otherwise;
 *  4. a stop ramp (epac_setpoint_stop) replaces all of it: v_d in use goes
 *     from where it starts to 0 at the stop's deceleration, v̇_d = the ramp's
 *     slope, then holds 0; the master's set-points are ignored meanwhile.
 *
 * A start (epac_setpoint_start, at every Enable) puts the set-point in use
 * at the measured velocity with v̇_d = 0 and forgets every earlier command:
 * an Enable never chases an old target.  So the set-point in use is always
 * within v_max and a_max, whatever the master sent or failed to send.
 */
#ifndef EPAC_SETPOINT_H
#define EPAC_SETPOINT_H

#include <stdbool.h>
#include <stdint.h>

/** The first-order hold extends v_d for at most this long after a
 *  set-point [s] (the default watchdog period); after it v_d holds. */
#define EPAC_SETPOINT_HOLD_MAX_S 0.1f

/** Limits of the shaping. */
typedef struct {
    float dt_s;             /**< control period [s], > 0 */
    float v_max_m_per_s;    /**< |v_d| limit [m/s], 0 = none */
    float a_max_m_per_s2;   /**< |v̇_d| limit [m/s^2], 0 = none */
} epac_setpoint_config_t;

/** Why the set-point in use differs from the master's (this period). */
#define EPAC_SP_LIMITED_V    0x01u /**< clamped at v_max */
#define EPAC_SP_LIMITED_A    0x02u /**< slewed at a_max */
#define EPAC_SP_RAMP         0x04u /**< a stop ramp runs */
#define EPAC_SP_HOLD_ENDED   0x08u /**< the hold ran out: v_d held */

typedef struct {
    epac_setpoint_config_t cfg; /**< limits */
    /* the master's last set-point */
    float cmd_vd_m_per_s;   /**< v_d as sent [m/s] */
    float cmd_ad_m_per_s2;  /**< v̇_d as sent [m/s^2] */
    uint32_t age;           /**< periods since it was sent */
    /* in use */
    float vd_m_per_s;       /**< v_d in use, last period [m/s] */
    float ad_m_per_s2;      /**< v̇_d in use, last period [m/s^2] */
    bool ramp;              /**< a stop ramp runs */
    float ramp_a_m_per_s2;  /**< its deceleration [m/s^2], > 0 */
    uint8_t limited;        /**< EPAC_SP_* of the last period */
} epac_setpoint_f32_t;

/** Limits in force (the config validated by the caller: dt > 0, limits >= 0
 *  and finite), then a start at 0 m/s. */
void epac_setpoint_init_f32(epac_setpoint_f32_t *S, const epac_setpoint_config_t *cfg);

/** New limits, the set-point in use kept (a setting changed while
 *  disabled). */
void epac_setpoint_configure_f32(epac_setpoint_f32_t *S, const epac_setpoint_config_t *cfg);

/** Start from the measured velocity v_m_per_s (finite): the set-point in
 *  use is v, v̇_d = 0, the master's command is v with no slope, no ramp. */
void epac_setpoint_start_f32(epac_setpoint_f32_t *S, float v_m_per_s);

/** The master's new set-point (the caller checked that both are finite and
 *  |v_d| <= v_max); ignored while a stop ramp runs. */
void epac_setpoint_set_f32(epac_setpoint_f32_t *S, float vd_m_per_s, float vd_dot_m_per_s2);

/** Start a stop ramp from v_from_m_per_s (within ±v_max) to 0 at
 *  a_m_per_s2 (> 0); a ramp under way goes on as it is. */
void epac_setpoint_stop_f32(epac_setpoint_f32_t *S, float v_from_m_per_s, float a_m_per_s2);

/** One control period: the set-point in use (vd_m_per_s, ad_m_per_s2) and
 *  the reasons it was limited (limited). */
void epac_setpoint_step_f32(epac_setpoint_f32_t *S);

/** A stop ramp has brought v_d in use to 0. */
bool epac_setpoint_ramp_done(const epac_setpoint_f32_t *S);

#endif /* EPAC_SETPOINT_H */
