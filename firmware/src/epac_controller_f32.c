/*
 * epac_controller_f32.c - the computed-force controller, eq. (16), and the two
 * comparison baselines.
 */
#include <stddef.h>
#include "epac/epac_config.h"
#include "epac/epac_controller.h"

void epac_controller_init_f32(epac_controller_f32_t *S, const epac_config_f32_t *cfg)
{
    EPAC_ASSERT(S != NULL && cfg != NULL);
    S->mass_kg = cfg->model.mass_kg;
    S->k_per_s = cfg->gains.k_per_s;
    S->sigma12_ns_per_m = cfg->model.sigma1_ns_per_m + cfg->model.sigma2_ns_per_m;
    S->sigma0_n_per_m = cfg->model.sigma0_n_per_m;
    S->sigma1_ns_per_m = cfg->model.sigma1_ns_per_m;
    S->mode = cfg->mode;
}

float epac_controller_step_f32(const epac_controller_f32_t *S, float v_m_per_s,
                               float vd_m_per_s, float vd_dot_m_per_s2,
                               float zhat_m, float alpha_hat, float rho_per_s)
{
    EPAC_ASSERT(S != NULL);
    const float vtilde = v_m_per_s - vd_m_per_s;
    /* m (v̇_d - k ṽ): the feedback part, common to every mode */
    float u = S->mass_kg * (vd_dot_m_per_s2 - S->k_per_s * vtilde);
    if (S->mode == EPAC_MODE_NONE) {
        return u;
    }
    /* (σ1 + σ2) v: cancels the linear part of the friction */
    u += S->sigma12_ns_per_m * v_m_per_s;
    if (S->mode == EPAC_MODE_VISCOUS) {
        return u;
    }
    /* σ0 ẑ - σ1 α̂ ẑ v / z_ss(v): cancels the friction state's part */
    u += S->sigma0_n_per_m * zhat_m - S->sigma1_ns_per_m * alpha_hat * zhat_m * rho_per_s;
    return u;
}
