/*
 * epac_controller.h - the computed-force controller of eq. (16):
 *
 *   u = m (v̇_d - k ṽ) + (σ1 + σ2) v + σ0 ẑ - σ1 α̂ ẑ v / z_ss(v),   ṽ = v - v_d,
 *
 * and two baselines for comparison (epac_mode_t).
 */
#ifndef EPAC_CONTROLLER_H
#define EPAC_CONTROLLER_H

#include "epac/epac_params.h"

typedef struct {
    float mass_kg;          /**< m [kg] */
    float k_per_s;          /**< k [1/s] */
    float sigma12_ns_per_m; /**< σ1 + σ2 [N s/m] */
    float sigma0_n_per_m;   /**< σ0 [N/m] */
    float sigma1_ns_per_m;  /**< σ1 [N s/m] */
    epac_mode_t mode;       /**< which law */
} epac_controller_f32_t;

/** Coefficients from a validated config.  The controller has no state, so
 *  there is no reset. */
void epac_controller_init_f32(epac_controller_f32_t *S, const epac_config_f32_t *cfg);

/** Commanded force [N] before any limit: eq. (16) in EPAC_MODE_ADAPTIVE,
 *  m(v̇_d - k ṽ) + (σ1+σ2) v in EPAC_MODE_VISCOUS, m(v̇_d - k ṽ) in
 *  EPAC_MODE_NONE.  rho_per_s = ρ(v) = v / z_ss(v). */
float epac_controller_step_f32(const epac_controller_f32_t *S, float v_m_per_s,
                               float vd_m_per_s, float vd_dot_m_per_s2,
                               float zhat_m, float alpha_hat, float rho_per_s);

#endif /* EPAC_CONTROLLER_H */
