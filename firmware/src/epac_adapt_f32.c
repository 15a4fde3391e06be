/*
 * epac_adapt_f32.c - the adaptation law, eq. (17), explicit Euler with
 * conditional integration against a force limit (see epac_adapt.h).
 */
#include <stddef.h>
#include "epac/epac_config.h"
#include "epac/epac_adapt.h"

void epac_adapt_init_f32(epac_adapt_f32_t *S, const epac_config_f32_t *cfg)
{
    EPAC_ASSERT(S != NULL && cfg != NULL && cfg->model.mass_kg > 0.0f);
    S->gamma = cfg->gains.gamma;
    S->sigma1_over_m_per_s = cfg->model.sigma1_ns_per_m / cfg->model.mass_kg;
    S->alpha_hat0 = cfg->gains.alpha_hat0;
    S->frozen_count = 0u;
    epac_adapt_reset_f32(S);
}

void epac_adapt_reset_f32(epac_adapt_f32_t *S)
{
    EPAC_ASSERT(S != NULL);
    S->alpha_hat = S->alpha_hat0;
}

void epac_adapt_step_f32(epac_adapt_f32_t *S, const epac_adapt_in_f32_t *in,
                         float dt_s)
{
    EPAC_ASSERT(S != NULL && in != NULL);
    const float phi = in->zhat_m * in->rho_per_s;     /* ẑ v / z_ss(v) */
    const float rate = S->gamma
                       * (in->e_o_m_per_s + S->sigma1_over_m_per_s * in->vtilde_m_per_s)
                       * phi;
    const float dalpha = rate * dt_s;
    /* sign of the change this update causes in u via -σ1 α̂ ẑ ρ (eq. 16) */
    const float du_sign = -phi * dalpha;
    if ((in->sat_dir > 0 && du_sign > 0.0f) || (in->sat_dir < 0 && du_sign < 0.0f)) {
        S->frozen_count++;
        return;
    }
    S->alpha_hat += dalpha;
}
