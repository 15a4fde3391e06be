/*
 * epac_friction_f32.c - the elastoplastic friction model as the compensator
 * knows it, float32 (section 2 of the paper, docs/model.md).
 */
#include <math.h>
#include <stddef.h>
#include "epac/epac_config.h"
#include "epac/epac_friction.h"
#include "epac/epac_mathf.h"

#define EPAC_PI_F 3.14159265358979f

void epac_friction_init_f32(epac_friction_f32_t *S, const epac_model_f32_t *model)
{
    EPAC_ASSERT(S != NULL && model != NULL);
    EPAC_ASSERT(model->sigma0_n_per_m > 0.0f && model->vs_m_per_s > 0.0f);
    S->fc_n = model->fc_n;
    S->dfs_n = model->fs_n - model->fc_n;
    S->inv_vs_s_per_m = 1.0f / model->vs_m_per_s;
    S->sigma0_n_per_m = model->sigma0_n_per_m;
    S->inv_sigma0_m_per_n = 1.0f / model->sigma0_n_per_m;
    S->k_ba = model->k_ba;
}

/* eq. (23), magnitude.  For |v| >> v_s the exponent underflows to 0 cleanly. */
float epac_fss_mag_f32(const epac_friction_f32_t *S, float v_m_per_s)
{
    const float r = v_m_per_s * S->inv_vs_s_per_m;
    return S->fc_n + S->dfs_n * epac_expf(-(r * r));
}

/* eq. (23) with sgn(v); sgn(0) = 0. */
float epac_fss_f32(const epac_friction_f32_t *S, float v_m_per_s)
{
    if (v_m_per_s > 0.0f) {
        return epac_fss_mag_f32(S, v_m_per_s);
    }
    if (v_m_per_s < 0.0f) {
        return -epac_fss_mag_f32(S, v_m_per_s);
    }
    return 0.0f;
}

/* eq. (4): f_ss/σ0, and at v = 0 the limit from 0+, f_M/σ0 (= |f_ss(0)|/σ0). */
float epac_zss_f32(const epac_friction_f32_t *S, float v_m_per_s)
{
    const float mag = epac_fss_mag_f32(S, v_m_per_s) * S->inv_sigma0_m_per_n;
    return (v_m_per_s < 0.0f) ? -mag : mag;
}

/* eq. (24) */
float epac_zba_f32(const epac_friction_f32_t *S, float v_m_per_s)
{
    return S->k_ba * epac_zss_f32(S, v_m_per_s);
}

/* eqs. (6)-(7), evaluated on magnitudes when the signs of z and v agree. */
float epac_alpha_f32(const epac_friction_f32_t *S, float z_m, float v_m_per_s)
{
    const bool same_sign = (z_m > 0.0f && v_m_per_s > 0.0f) ||
                           (z_m < 0.0f && v_m_per_s < 0.0f);
    if (!same_sign) {
        return 0.0f;
    }
    const float zss = fabsf(epac_zss_f32(S, v_m_per_s));
    const float zba = S->k_ba * zss;
    const float az = fabsf(z_m);
    if (az <= zba) {
        return 0.0f;
    }
    if (az >= zss) {
        return 1.0f;
    }
    const float arg = EPAC_PI_F * (az - 0.5f * (zss + zba)) / (zss - zba);
    return 0.5f * sinf(arg) + 0.5f;
}

/* v / z_ss(v) = σ0 |v| / |f_ss(v)|: both carry sgn(v), so the ratio is >= 0;
 * the divisor is >= f_m > 0. */
float epac_rho_f32(const epac_friction_f32_t *S, float v_m_per_s)
{
    return S->sigma0_n_per_m * fabsf(v_m_per_s) / epac_fss_mag_f32(S, v_m_per_s);
}
