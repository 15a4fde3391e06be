/*
 * epac_adapt.h - the adaptation law of eq. (17):
 *
 *   d/dt α̂ = γ (e_o + σ1 ṽ / m) ẑ v / z_ss(v) = γ (e_o + σ1 ṽ / m) ẑ ρ(v).
 *
 * With a force limit active, α̂ must not wind up against it: see
 * epac_adapt_step_f32.
 */
#ifndef EPAC_ADAPT_H
#define EPAC_ADAPT_H

#include <stdint.h>
#include "epac/epac_params.h"

/** Signals of one sample that drive eq. (17). */
typedef struct {
    float e_o_m_per_s;      /**< e_o = v - v̂ [m/s] */
    float vtilde_m_per_s;   /**< ṽ = v - v_d [m/s] */
    float zhat_m;           /**< ẑ [m] */
    float rho_per_s;        /**< ρ(v) = v / z_ss(v) [1/s] */
    int8_t sat_dir;         /**< +1/-1: the force this sample produced was
                                 clipped at +/-limit; 0: not clipped */
} epac_adapt_in_f32_t;

typedef struct {
    float gamma;            /**< γ [s/m^2] */
    float sigma1_over_m_per_s; /**< σ1/m [1/s] */
    float alpha_hat0;       /**< α̂ after reset [-] */
    float alpha_hat;        /**< α̂ [-] */
    uint32_t frozen_count;  /**< steps skipped by the anti-windup rule */
} epac_adapt_f32_t;

/** Coefficients from a validated config, then reset. */
void epac_adapt_init_f32(epac_adapt_f32_t *S, const epac_config_f32_t *cfg);

/** α̂ back to the configured α̂0: the adapted value is discarded, because it
 *  is only meaningful together with the observer's ẑ, which reset clears as
 *  well.  The frozen counter is kept (it is a diagnostic). */
void epac_adapt_reset_f32(epac_adapt_f32_t *S);

/**
 * Integrate eq. (17) over dt_s from the signals of the previous sample
 * (explicit Euler: α̂ += dt γ (e_o + σ1 ṽ/m) ẑ ρ).
 *
 * Explicit Euler suffices because adaptation is slow: through eq. (16) α̂
 * feeds back on ṽ with a loop gain of about γ (σ1/m)^2 (ẑ ρ)^2, and with
 * |ẑ ρ| <= (f_M/σ0)(σ0 V_M/f_m) (=40 m/s at V_M = 10 m/s) the paper's γ gives
 * a loop rate below 160 1/s: stable while that times dt stays < 2 (dt < 12 ms).
 *
 * Anti-windup (project choice): when in->sat_dir says the force was clipped
 * and this update would push the commanded force further into that limit
 * (the α̂ term of eq. (16) is -σ1 α̂ ẑ ρ, so the push is -σ1 ẑ ρ Δα̂), the
 * update is skipped and counted; updates that lead out of the limit pass.
 * This is conditional integration: α̂ never integrates an error that the
 * actuator cannot act on.
 */
void epac_adapt_step_f32(epac_adapt_f32_t *S, const epac_adapt_in_f32_t *in,
                         float dt_s);

#endif /* EPAC_ADAPT_H */
