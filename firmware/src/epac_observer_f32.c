/*
 * epac_observer_f32.c - the adaptive observer, eq. (14), advanced by the
 * trapezoidal rule on its linear form (see epac_observer.h for the method).
 */
#include <math.h>
#include <stddef.h>
#include "epac/epac_config.h"
#include "epac/epac_observer.h"

/* Smallest accepted determinant of (I - dt/2 M1).  For a Hurwitz M it is
 * 1 - dt/2 trace + dt^2/4 det > 1; it only nears zero when dt is far beyond
 * the accuracy limit of the header, so this guards against nonsense, not
 * against ordinary operation. */
#define OBS_DET_MIN 1.0e-3f

void epac_observer_init_f32(epac_observer_f32_t *S, const epac_config_f32_t *cfg)
{
    EPAC_ASSERT(S != NULL && cfg != NULL && cfg->model.mass_kg > 0.0f);
    const epac_model_f32_t *m = &cfg->model;
    const epac_gains_f32_t *g = &cfg->gains;
    const float inv_m = 1.0f / m->mass_kg;
    const float b1 = m->sigma1_ns_per_m * inv_m;

    S->inv_mass_per_kg = inv_m;
    S->b1_per_s = b1;
    S->a12_n_per_m_kg = -m->sigma0_n_per_m * inv_m;
    /* rows of M without the q terms, and w, from eq. (14) expanded (header);
     * sk = ko_sign k_o is the signed injection gain (-k_o as printed) */
    const float sk = g->ko_sign * g->ko;
    S->m11_per_s = -(m->sigma1_ns_per_m + m->sigma2_ns_per_m) * inv_m
                   - g->l1_per_s - sk * b1;
    S->m21 = 1.0f - g->l2 + sk;
    S->w1_per_s = g->l1_per_s + sk * b1;
    S->w2 = g->l2 - sk;
    epac_observer_reset_f32(S);
}

void epac_observer_reset_f32(epac_observer_f32_t *S)
{
    EPAC_ASSERT(S != NULL);
    S->vhat_m_per_s = 0.0f;
    S->zhat_m = 0.0f;
    S->v_prev_m_per_s = 0.0f;
    S->q_prev_per_s = 0.0f;
    S->primed = false;
}

/* Right-hand side dx̂/dt = M(q) x̂ + w(v, u) of eq. (14). */
static void obs_rhs(const epac_observer_f32_t *S, float vhat, float zhat,
                    float v, float q, float u, float *dv, float *dz)
{
    *dv = S->m11_per_s * vhat + (S->a12_n_per_m_kg + q * S->b1_per_s) * zhat
          + S->w1_per_s * v + S->inv_mass_per_kg * u;
    *dz = S->m21 * vhat - q * zhat + S->w2 * v;
}

epac_status_t epac_observer_step_f32(epac_observer_f32_t *S, float v_m_per_s,
                                     float q_per_s, float u_n, float dt_s)
{
    EPAC_ASSERT(S != NULL);
    if (!S->primed) {
        S->v_prev_m_per_s = v_m_per_s;
        S->q_prev_per_s = q_per_s;
        S->primed = true;
        return EPAC_OK;
    }
    const float h = 0.5f * dt_s;

    /* explicit half: x̂0 + dt/2 (M0 x̂0 + w0) + dt/2 w1 */
    float dv0 = 0.0f;
    float dz0 = 0.0f;
    obs_rhs(S, S->vhat_m_per_s, S->zhat_m, S->v_prev_m_per_s, S->q_prev_per_s,
            u_n, &dv0, &dz0);
    const float r1 = S->vhat_m_per_s + h * (dv0 + S->w1_per_s * v_m_per_s
                                            + S->inv_mass_per_kg * u_n);
    const float r2 = S->zhat_m + h * (dz0 + S->w2 * v_m_per_s);

    /* implicit half: (I - dt/2 M1) x̂1 = r, solved by Cramer's rule */
    const float a11 = 1.0f - h * S->m11_per_s;
    const float a12 = -h * (S->a12_n_per_m_kg + q_per_s * S->b1_per_s);
    const float a21 = -h * S->m21;
    const float a22 = 1.0f + h * q_per_s;
    const float det = a11 * a22 - a12 * a21;
    if (!(fabsf(det) > OBS_DET_MIN)) {
        return EPAC_ERR_DIVERGED;   /* also catches det = NaN */
    }
    const float inv_det = 1.0f / det;
    const float vhat = (a22 * r1 - a12 * r2) * inv_det;
    const float zhat = (a11 * r2 - a21 * r1) * inv_det;
    /* x - x is 0 for a finite x, NaN for Inf and NaN: both finite in one compare */
    if (!((vhat - vhat) + (zhat - zhat) == 0.0f)) {
        return EPAC_ERR_DIVERGED;
    }
    S->vhat_m_per_s = vhat;
    S->zhat_m = zhat;
    S->v_prev_m_per_s = v_m_per_s;
    S->q_prev_per_s = q_per_s;
    return EPAC_OK;
}
