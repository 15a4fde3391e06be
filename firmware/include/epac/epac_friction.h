/*
 * epac_friction.h - what the compensator knows of the single-state
 * elastoplastic friction model (Dupont et al. 2002, section 2 of the paper):
 * the Stribeck curve f_ss, the steady-state deflection z_ss with its v = 0
 * limit, the break-away deflection z_ba and the phase function α.
 *
 * float32 twin of the SIL plant's double-precision model (sil/sil_plant.h);
 * the tests hold the two against each other.
 */
#ifndef EPAC_FRICTION_H
#define EPAC_FRICTION_H

#include "epac/epac_params.h"

/** Precomputed model coefficients.  Build with epac_friction_init_f32. */
typedef struct {
    float fc_n;             /**< f_m [N] */
    float dfs_n;            /**< f_M - f_m [N] */
    float inv_vs_s_per_m;   /**< 1 / v_s [s/m] */
    float sigma0_n_per_m;   /**< σ0 [N/m] */
    float inv_sigma0_m_per_n; /**< 1 / σ0 [m/N] */
    float k_ba;             /**< z_ba / z_ss [-] */
} epac_friction_f32_t;

/** Copy the model into coefficients.  model must have passed
 *  epac_config_validate_f32 (asserted: σ0 > 0, v_s > 0). */
void epac_friction_init_f32(epac_friction_f32_t *S, const epac_model_f32_t *model);

/** |f_ss(v)| = f_m + (f_M - f_m) exp(-(v/v_s)^2) [N], eq. (23); >= f_m. */
float epac_fss_mag_f32(const epac_friction_f32_t *S, float v_m_per_s);

/** f_ss(v) = |f_ss(v)| sgn(v) [N], eq. (23); 0 at v = 0. */
float epac_fss_f32(const epac_friction_f32_t *S, float v_m_per_s);

/** z_ss(v) [m], eq. (4): f_ss(v)/σ0 for v != 0, the limit from 0+ (f_M/σ0)
 *  at v = 0.  Carries the sign of v; |z_ss| >= f_m/σ0 > 0 always. */
float epac_zss_f32(const epac_friction_f32_t *S, float v_m_per_s);

/** z_ba(v) = k_ba z_ss(v) [m], eq. (24). */
float epac_zba_f32(const epac_friction_f32_t *S, float v_m_per_s);

/** α(z, v) [-], eqs. (6)-(7): 0 when signs differ (or z or v is 0) and in
 *  pre-sliding |z| <= |z_ba|; 1 when |z| >= |z_ss|; the sine blend between. */
float epac_alpha_f32(const epac_friction_f32_t *S, float z_m, float v_m_per_s);

/** ρ(v) = v / z_ss(v) = σ0 |v| / |f_ss(v)| [1/s], >= 0.  Every α̂-term of
 *  eqs. (14), (16), (17) is α̂ ẑ ρ(v); ρ is finite for every finite v and
 *  needs no division by a value that can reach zero. */
float epac_rho_f32(const epac_friction_f32_t *S, float v_m_per_s);

#endif /* EPAC_FRICTION_H */
