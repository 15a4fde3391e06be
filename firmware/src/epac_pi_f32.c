/*
 * epac_pi_f32.c - the PI velocity loop with acceleration feed-forward and
 * anti-windup (see epac_pi.h).
 */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "epac/epac_config.h"
#include "epac/epac_pi.h"

void epac_pi_init_f32(epac_pi_f32_t *S, const epac_config_f32_t *cfg)
{
    EPAC_ASSERT(S != NULL && cfg != NULL);
    EPAC_ASSERT(cfg->model.mass_kg > 0.0f && cfg->gains.ki_per_s2 >= 0.0f);
    memset(S, 0, sizeof(*S));
    S->m_kg = cfg->model.mass_kg;
    S->k_per_s = cfg->gains.k_per_s;
    S->ki_per_s2 = cfg->gains.ki_per_s2;
    const float mki = cfg->model.mass_kg * cfg->gains.ki_per_s2;
    S->i_max_m = (cfg->force_max_n > 0.0f && mki > 0.0f) ? cfg->force_max_n / mki : 0.0f;
    S->vel_avg = (cfg->robust.vel_avg == 1.0f);   /* 2 (auto) unresolved: a sample */
    epac_pi_reset_f32(S);
}

void epac_pi_reset_f32(epac_pi_f32_t *S)
{
    EPAC_ASSERT(S != NULL);
    S->i_m = 0.0f;
    S->vtilde_m_per_s = 0.0f;
}

float epac_pi_step_f32(epac_pi_f32_t *S, const epac_pi_in_f32_t *in)
{
    EPAC_ASSERT(S != NULL && in != NULL);
    const float dt = in->dt_s;
    /* the set-point the measurement describes: at the tick, or half a
     * period back for a mean over the period */
    const float vd = S->vel_avg ? in->vd_m_per_s - 0.5f * dt * in->vd_dot_m_per_s2
                                : in->vd_m_per_s;
    const float vtilde = in->v_m_per_s - vd;
    /* conditional integration: while the last force was clipped at +limit,
     * an error below the set-point (ṽ < 0: I falls, -k_i I raises u) would
     * wind further into it; likewise at -limit with ṽ > 0 */
    const bool winds = (in->clipped_dir > 0 && vtilde < 0.0f) ||
                       (in->clipped_dir < 0 && vtilde > 0.0f);
    if (winds) {
        S->counters.held++;
    } else {
        float i = S->i_m + vtilde * dt;
        if (S->i_max_m > 0.0f && fabsf(i) > S->i_max_m) {
            i = (i > 0.0f) ? S->i_max_m : -S->i_max_m;
            S->counters.clamped++;
        }
        S->i_m = i;
    }
    S->vtilde_m_per_s = vtilde;
    return S->m_kg * (in->vd_dot_m_per_s2 - S->k_per_s * vtilde - S->ki_per_s2 * S->i_m);
}
