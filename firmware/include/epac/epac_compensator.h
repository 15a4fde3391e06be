/*
 * epac_compensator.h - the adaptive friction compensator of section 3 of the
 * paper: adaptive observer (eq. 14), adaptation law (eq. 17) and computed-force
 * controller (eq. 16), with an optional force limit, tied into one step.
 *
 *   epac_compensator_f32_t comp;                 caller owns the storage
 *   epac_compensator_init_f32(&comp, &cfg, &bad);  validates cfg once; bad names a bad field
 *   every period: epac_compensator_step_f32(&comp, &in, &out);  out.u_n
 */
#ifndef EPAC_COMPENSATOR_H
#define EPAC_COMPENSATOR_H

#include <stdbool.h>
#include <stdint.h>
#include "epac/epac_params.h"
#include "epac/epac_friction.h"
#include "epac/epac_observer.h"
#include "epac/epac_adapt.h"
#include "epac/epac_controller.h"
#include "epac/epac_robust.h"
#include "epac/epac_pi.h"

/** One sample in. */
typedef struct {
    float v_m_per_s;        /**< measured velocity v [m/s] */
    float vd_m_per_s;       /**< desired velocity v_d [m/s] */
    float vd_dot_m_per_s2;  /**< desired acceleration v̇_d [m/s^2] */
    float dt_s;             /**< time since the previous step [s] */
} epac_comp_in_f32_t;

/** One sample out: the force to apply and the estimates behind it. */
typedef struct {
    float u_n;              /**< force to apply until the next step [N] */
    float u_cmd_n;          /**< force before the limit [N] */
    float vhat_m_per_s;     /**< v̂ [m/s] */
    float zhat_m;           /**< ẑ [m] */
    float alpha_hat;        /**< α̂ [-] */
    float e_o_m_per_s;      /**< e_o = v - v̂ [m/s] */
    float vtilde_m_per_s;   /**< ṽ = v - v_d [m/s] */
    bool saturated;         /**< u_n was clipped by the force limit */
} epac_comp_out_f32_t;

/** Diagnostic counters; never reset except by init. */
typedef struct {
    uint32_t steps;         /**< steps that produced a force */
    uint32_t input_rejects; /**< steps refused for a bad input */
    uint32_t saturations;   /**< steps whose force was clipped */
    uint32_t diverged;      /**< estimator resets after a non-finite state */
} epac_comp_counters_t;

typedef struct {
    epac_friction_f32_t friction;     /**< model knowledge */
    epac_observer_f32_t observer;     /**< eq. (14) */
    epac_adapt_f32_t adapt;           /**< eq. (17) */
    epac_controller_f32_t controller; /**< eq. (16) */
    epac_robust_f32_t robust;         /**< the robust mode's estimator and law */
    epac_pi_f32_t pi;                 /**< the PI mode's loop */
    float force_max_n;      /**< |u| limit [N], 0 = none */
    bool limited;           /**< force_max_n > 0 (decided once, at init) */
    float dt_nominal_s;     /**< configured period [s] */
    float dt_max_s;         /**< longest accepted period [s] */
    epac_mode_t mode;       /**< control law */
    epac_adapt_in_f32_t pending; /**< eq. (17) signals of the previous sample */
    float u_prev_n;         /**< force applied since the previous sample [N] */
    bool primed;            /**< pending/u_prev hold a real sample */
    epac_comp_out_f32_t out;       /**< last output */
    epac_comp_counters_t counters; /**< diagnostics */
    uint32_t magic;         /**< set by a successful init (assert aid) */
} epac_compensator_f32_t;

/** Validate cfg (epac_config_validate_f32; *bad_param names a bad field, may
 *  be NULL) and build every module from it.  On error S is still safe to step:
 *  it outputs 0 N and returns EPAC_ERR_STATE until a good init. */
epac_status_t epac_compensator_init_f32(epac_compensator_f32_t *S,
                                        const epac_config_f32_t *cfg,
                                        epac_param_id_t *bad_param);

/** Clear the estimator: v̂ = ẑ = 0, α̂ = α̂0 (the adapted value is discarded,
 *  see epac_adapt_reset_f32), force history 0.  Tuning and counters kept.
 *  Call when the drive is (re-)enabled. */
void epac_compensator_reset_f32(epac_compensator_f32_t *S);

/** A sample is missing (the encoder read failed): the caller applies 0 N over
 *  the coming period.  The estimates v̂, ẑ, α̂ are kept; the next step
 *  restarts the integration from its own sample instead of integrating over
 *  an interval whose force and velocity are unknown. */
void epac_compensator_skip_f32(epac_compensator_f32_t *S);

/**
 * One control period.  Order, so that u uses the newest measurement:
 *  1. α̂ over the elapsed dt from the previous sample's signals (eq. 17,
 *     explicit Euler, anti-windup: epac_adapt_step_f32);
 *  2. observer from the previous sample to this one with the force that was
 *     actually applied (eq. 14, trapezoidal: epac_observer_step_f32);
 *  3. u from eq. (16) (or a baseline mode) with this sample's v, v̂, ẑ, α̂;
 *     clipped to +/-force_max_n when a limit is set.
 * In EPAC_MODE_ROBUST steps 1-3 are epac_robust_step_f32 instead (its own
 * estimator; the paper's observer and adaptation do not run), told the force
 * applied over the last period and whether it was clipped; out->alpha_hat
 * is then α(ẑ, v) in [0, 1] and out->vhat_m_per_s its velocity predictor;
 * robust.counters.frozen_clip counts its adaptation steps held because the
 * force was clipped.
 * In EPAC_MODE_PI they are epac_pi_step_f32 (no estimator: v̂, ẑ, α̂ and e_o
 * are 0), told on which side the force was clipped; pi.counters.held counts
 * its integration steps held by the anti-windup.  EPAC_MODE_FORCE steps the
 * same PI law: it is the velocity loop of the force mode's stop ramps,
 * whose force set-point itself goes through epac_compensator_force_step_f32.  The active mode's count of
 * either kind is epac_compensator_frozen_count (the drive's FlagAdaptFrozen
 * and the SIL's adapt_frozen read it).
 *
 * The sampled velocity loop is ṽ(n+1) ≈ (1 - k dt) ṽ(n): stable for
 * k dt < 2, well damped for k dt <= 1.  Validation enforces k dt_nominal <= 1
 * and a step refuses dt > EPAC_DT_MAX_FACTOR dt_nominal, so k dt < 2 always.
 *
 * Returns EPAC_OK; EPAC_ERR_INPUT when v, v_d, v̇_d or dt is not finite or dt
 * is outside (0, dt_max] (out->u_n = 0, counted; as epac_compensator_skip_f32);
 * EPAC_ERR_DIVERGED when the estimator state became non-finite (estimator
 * reset, out->u_n = 0, counted); EPAC_ERR_STATE before a successful init.
 * In every error case the force is 0 N, the safe output.  The output is
 * always also in S->out; out may be NULL when the caller reads it there
 * (the application does: one copy less per tick).
 */
epac_status_t epac_compensator_step_f32(epac_compensator_f32_t *S,
                                        const epac_comp_in_f32_t *in,
                                        epac_comp_out_f32_t *out);

/**
 * One control period of the force mode (EPAC_MODE_FORCE) while the force
 * set-point drives: u = f_d_n clipped to +/-force_max_n when a limit is set,
 * counted as a saturation and flagged (out->saturated) as in every mode;
 * v̂, ẑ, α̂, e_o and ṽ are 0 (no estimator, no velocity set-point).  The PI
 * law's anti-windup is told on which side the force was clipped, so that a
 * stop ramp that follows (epac_compensator_step_f32) starts from it.
 * Returns EPAC_OK; EPAC_ERR_INPUT when v or f_d is not finite or dt is
 * outside (0, dt_max] (0 N, counted; as epac_compensator_skip_f32);
 * EPAC_ERR_STATE before a successful init.  out may be NULL (S->out).
 */
epac_status_t epac_compensator_force_step_f32(epac_compensator_f32_t *S, float v_m_per_s,
                                              float f_d_n, float dt_s,
                                              epac_comp_out_f32_t *out);

/** The model monitor: true while the robust mode finds its friction model
 *  at odds with the axis (epac_robust.h); false in the other modes. */
bool epac_compensator_model_bad(const epac_compensator_f32_t *S);

/** Steps whose adaptation or integration the active mode held against the
 *  force limit (anti-windup) since init: the paper mode's α̂ (adapt), the
 *  robust mode's estimates, the PI mode's integral. */
uint32_t epac_compensator_frozen_count(const epac_compensator_f32_t *S);

/** The outputs of the last step (u, û, ẑ, α̂, e_o, ṽ), read-only. */
const epac_comp_out_f32_t *epac_compensator_output(const epac_compensator_f32_t *S);

/** In the robust mode, copy its estimates (epac_robust_estimates_f32) into
 *  *e and return true; in every other mode return false, *e untouched. */
bool epac_compensator_estimates(const epac_compensator_f32_t *S, epac_robust_estimates_t *e);

#endif /* EPAC_COMPENSATOR_H */
