/*
 * epac_params_f32.c - the compensator's config: defaults (the paper's Tables
 * 1 and 2, epac_defaults.h), named access to its fields, and its one
 * validation function with the stability bounds (see epac_params.h).
 */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "epac/epac_config.h"
#include "epac/epac_defaults.h"
#include "epac/epac_params.h"

void epac_config_default_f32(epac_config_f32_t *cfg)
{
    EPAC_ASSERT(cfg != NULL);
    memset(cfg, 0, sizeof(*cfg));
    /* Table 1 */
    cfg->model.mass_kg = (float)EPAC_DEFAULT_M;
    cfg->model.sigma0_n_per_m = (float)EPAC_DEFAULT_SIGMA0;
    cfg->model.sigma1_ns_per_m = (float)EPAC_DEFAULT_SIGMA1;
    cfg->model.sigma2_ns_per_m = (float)EPAC_DEFAULT_SIGMA2;
    cfg->model.fc_n = (float)EPAC_DEFAULT_FC;
    cfg->model.fs_n = (float)EPAC_DEFAULT_FS;
    /* eq. (23): exp(-(1000 v)^2), eq. (24): z_ba = 0.7169 z_ss */
    cfg->model.vs_m_per_s = (float)EPAC_DEFAULT_VS;
    cfg->model.k_ba = (float)EPAC_DEFAULT_KBA;
    /* Table 2 */
    cfg->gains.l1_per_s = (float)EPAC_DEFAULT_L1;
    cfg->gains.l2 = (float)EPAC_DEFAULT_L2;
    cfg->gains.k_per_s = (float)EPAC_DEFAULT_K;
    cfg->gains.ko = (float)EPAC_DEFAULT_KO;
    cfg->gains.gamma = (float)EPAC_DEFAULT_GAMMA;
    cfg->gains.alpha_hat0 = (float)EPAC_DEFAULT_ALPHA_HAT0;   /* project choice */
    cfg->gains.ki_per_s2 = (float)EPAC_DEFAULT_KI;             /* the PI mode's, epac_pi.h */
    /* +1: the sign the paper's error equation and Lyapunov argument need;
     * eq. (14) as printed (-1) makes the observer unstable for
     * q = α̂ ρ < 6.59 1/s, i.e. in all slow motion (docs/firmware.md, "The k_o sign") */
    cfg->gains.ko_sign = (float)EPAC_DEFAULT_KO_SIGN;
    cfg->dt_s = 1.0f / (float)EPAC_CTRL_RATE_HZ_DEFAULT;
    cfg->force_max_n = (float)EPAC_DEFAULT_FORCE_MAX;
    cfg->v_max_m_per_s = (float)EPAC_DEFAULT_V_MAX;
    cfg->mode = EPAC_MODE_ADAPTIVE;
    /* the robust mode's tuning (project choices, epac_defaults.h) */
    cfg->robust.vel_avg = (float)EPAC_DEFAULT_ROB_VEL_AVG;
    cfg->robust.lo_per_s = (float)EPAC_DEFAULT_ROB_LO;
    cfg->robust.g_mass = (float)EPAC_DEFAULT_ROB_GM;
    cfg->robust.g_sigma0 = (float)EPAC_DEFAULT_ROB_GSIGMA0;
    cfg->robust.g_fc = (float)EPAC_DEFAULT_ROB_GFC;
    cfg->robust.g_sigma1 = (float)EPAC_DEFAULT_ROB_GSIGMA1;
    cfg->robust.g_sigma2 = (float)EPAC_DEFAULT_ROB_GSIGMA2;
    cfg->robust.p_min = (float)EPAC_DEFAULT_ROB_PMIN;
    cfg->robust.p_max = (float)EPAC_DEFAULT_ROB_PMAX;
    cfg->robust.v_on_m_per_s = (float)EPAC_DEFAULT_ROB_VON;
}

/* Byte offset of each float field in epac_config_f32_t; 0 marks the ids that
 * are not floats (NONE, MODE): offset 0 is model.mass_kg, which is MASS. */
#define FIELD(member) offsetof(epac_config_f32_t, member)
static const size_t param_offset[EPAC_PARAM_COUNT] = {
    [EPAC_PARAM_SIGMA0] = FIELD(model.sigma0_n_per_m),
    [EPAC_PARAM_SIGMA1] = FIELD(model.sigma1_ns_per_m),
    [EPAC_PARAM_SIGMA2] = FIELD(model.sigma2_ns_per_m),
    [EPAC_PARAM_FC] = FIELD(model.fc_n),
    [EPAC_PARAM_FS] = FIELD(model.fs_n),
    [EPAC_PARAM_VS] = FIELD(model.vs_m_per_s),
    [EPAC_PARAM_KBA] = FIELD(model.k_ba),
    [EPAC_PARAM_L1] = FIELD(gains.l1_per_s),
    [EPAC_PARAM_L2] = FIELD(gains.l2),
    [EPAC_PARAM_K] = FIELD(gains.k_per_s),
    [EPAC_PARAM_KO] = FIELD(gains.ko),
    [EPAC_PARAM_GAMMA] = FIELD(gains.gamma),
    [EPAC_PARAM_ALPHA_HAT0] = FIELD(gains.alpha_hat0),
    [EPAC_PARAM_DT] = FIELD(dt_s),
    [EPAC_PARAM_FORCE_MAX] = FIELD(force_max_n),
    [EPAC_PARAM_KO_SIGN] = FIELD(gains.ko_sign),
    [EPAC_PARAM_V_MAX] = FIELD(v_max_m_per_s),
    [EPAC_PARAM_ROB_VEL_AVG] = FIELD(robust.vel_avg),
    [EPAC_PARAM_ROB_LO] = FIELD(robust.lo_per_s),
    [EPAC_PARAM_ROB_G_MASS] = FIELD(robust.g_mass),
    [EPAC_PARAM_ROB_G_SIGMA0] = FIELD(robust.g_sigma0),
    [EPAC_PARAM_ROB_G_FC] = FIELD(robust.g_fc),
    [EPAC_PARAM_ROB_G_SIGMA1] = FIELD(robust.g_sigma1),
    [EPAC_PARAM_ROB_G_SIGMA2] = FIELD(robust.g_sigma2),
    [EPAC_PARAM_ROB_P_MIN] = FIELD(robust.p_min),
    [EPAC_PARAM_ROB_P_MAX] = FIELD(robust.p_max),
    [EPAC_PARAM_ROB_V_ON] = FIELD(robust.v_on_m_per_s),
    [EPAC_PARAM_KI] = FIELD(gains.ki_per_s2),
};
#undef FIELD

static bool is_comp_param(epac_param_id_t id)
{
    return (int)id > (int)EPAC_PARAM_NONE && (int)id < (int)EPAC_PARAM_COUNT;
}

static bool is_float_param(epac_param_id_t id)
{
    return id == EPAC_PARAM_MASS || (is_comp_param(id) && param_offset[id] != 0u);
}

epac_status_t epac_param_get_f32(const epac_config_f32_t *cfg,
                                 epac_param_id_t id, float *value)
{
    EPAC_ASSERT(cfg != NULL && value != NULL);
    if (id == EPAC_PARAM_MODE) {
        *value = (float)cfg->mode;
        return EPAC_OK;
    }
    if (!is_float_param(id)) {
        return EPAC_ERR_UNKNOWN_PARAM;
    }
    memcpy(value, (const char *)cfg + param_offset[id], sizeof(*value));
    return EPAC_OK;
}

epac_status_t epac_param_set_f32(epac_config_f32_t *cfg, epac_param_id_t id,
                                 float value)
{
    EPAC_ASSERT(cfg != NULL);
    const epac_param_info_t *info = is_comp_param(id) ? epac_param_info(id) : NULL;
    if (info == NULL) {
        return EPAC_ERR_UNKNOWN_PARAM;
    }
    if (!isfinite(value)) {
        return EPAC_ERR_NOT_FINITE;
    }
    if (!epac_param_in_range(info, value)) {
        return EPAC_ERR_RANGE;
    }
    if (id == EPAC_PARAM_MODE) {
        cfg->mode = (epac_mode_t)(int)value;
        return EPAC_OK;
    }
    memcpy((char *)cfg + param_offset[id], &value, sizeof(value));
    return EPAC_OK;
}

float epac_config_speed_bound(const epac_config_f32_t *cfg)
{
    return (cfg->v_max_m_per_s > 0.0f) ? cfg->v_max_m_per_s : EPAC_V_UNLIMITED_M_PER_S;
}

float epac_config_observer_step_number(const epac_config_f32_t *cfg)
{
    /* |M(q)|_inf of epac_observer.h at the largest q = α̂ ρ the drive can
     * see, α̂ = 1 and ρ = σ0 |v| / |f_ss(v)| <= σ0 v_max / f_m */
    const epac_model_f32_t *m = &cfg->model;
    const epac_gains_f32_t *g = &cfg->gains;
    const float inv_m = 1.0f / m->mass_kg;
    const float sk = g->ko_sign * g->ko;
    const float b1 = m->sigma1_ns_per_m * inv_m;
    const float q = m->sigma0_n_per_m * epac_config_speed_bound(cfg) / m->fc_n;
    const float m11 = -(m->sigma1_ns_per_m + m->sigma2_ns_per_m) * inv_m - g->l1_per_s - sk * b1;
    const float m12 = -m->sigma0_n_per_m * inv_m + q * b1;
    const float m21 = 1.0f - g->l2 + sk;
    const float row1 = fabsf(m11) + fabsf(m12);
    const float row2 = fabsf(m21) + q;
    return cfg->dt_s * fmaxf(row1, row2);
}

float epac_config_adapt_loop_number(const epac_config_f32_t *cfg)
{
    /* see epac_adapt.h: the sampled (ṽ, α̃) loop is stable while
     * dt γ c^2 < k with c = (σ1/m) φ, φ = |ẑ ρ| <= (f_M/σ0)(σ0 v_max/f_m) */
    const epac_model_f32_t *m = &cfg->model;
    const float c = (m->sigma1_ns_per_m / m->mass_kg) *
                    (m->fs_n * epac_config_speed_bound(cfg) / m->fc_n);
    return cfg->dt_s * cfg->gains.gamma * c * c / cfg->gains.k_per_s;
}

/* Record a failure (status, constraint, the bound it sets on id) unless an
 * earlier one was recorded already. */
static void fail(epac_status_t *st, epac_param_fault_t *f, epac_status_t code,
                 epac_param_id_t id, epac_constraint_t constraint, float bound)
{
    if (*st == EPAC_OK) {
        *st = code;
        f->param = id;
        f->constraint = constraint;
        f->bound = bound;
    }
}

epac_status_t epac_param_check_value(const epac_param_info_t *info, float value,
                                     epac_param_fault_t *fault)
{
    EPAC_ASSERT(info != NULL);
    epac_param_fault_t f = {info->id, EPAC_CONSTRAINT_NONE, 0.0f};
    epac_status_t st = EPAC_OK;
    if (!isfinite(value)) {
        fail(&st, &f, EPAC_ERR_NOT_FINITE, info->id, EPAC_CONSTRAINT_FINITE, 0.0f);
    } else if (!epac_param_in_range(info, value)) {
        const uint16_t fl = info->flags;
        const bool below_zero = (fl & EPAC_PF_POSITIVE) != 0u && !(value > 0.0f);
        const epac_status_t code = below_zero ? EPAC_ERR_NOT_POSITIVE : EPAC_ERR_RANGE;
        if ((fl & EPAC_PF_SIGN) != 0u) {
            fail(&st, &f, code, info->id, EPAC_CONSTRAINT_SIGN, 1.0f);
        } else if ((fl & EPAC_PF_INTEGER) != 0u && value != floorf(value)) {
            fail(&st, &f, code, info->id, EPAC_CONSTRAINT_INTEGER, 0.0f);
        } else if (((fl & EPAC_PF_MIN_EXCL) != 0u) ? !(value > info->min) : !(value >= info->min)) {
            fail(&st, &f, code, info->id, EPAC_CONSTRAINT_MIN, info->min);
        } else {
            fail(&st, &f, code, info->id, EPAC_CONSTRAINT_MAX, info->max);
        }
    }
    if (fault != NULL) {
        *fault = (st == EPAC_OK) ? (epac_param_fault_t){EPAC_PARAM_NONE, EPAC_CONSTRAINT_NONE, 0.0f}
                                 : f;
    }
    return st;
}

/* The bound a product bound x * c <= limit sets on x, given x and the
 * product's value now (the product is linear in x): limit * x / product. */
static float linear_bound(float x, float product, float limit)
{
    return (product != 0.0f && isfinite(product)) ? limit * x / product : 0.0f;
}

/* A - Lc Hurwitz (the observer's linear part): l1 > -(σ1 + σ2)/m, l2 < 1. */
static EPAC_NOINLINE epac_status_t observer_hurwitz(const epac_config_f32_t *cfg,
                                                   epac_param_fault_t *f)
{
    const epac_model_f32_t *m = &cfg->model;
    epac_status_t st = EPAC_OK;
    const float l1_min = -(m->sigma1_ns_per_m + m->sigma2_ns_per_m) / m->mass_kg;
    if (!(cfg->gains.l1_per_s > l1_min)) {
        fail(&st, f, EPAC_ERR_UNSTABLE, EPAC_PARAM_L1, EPAC_CONSTRAINT_OBSERVER_L1, l1_min);
    } else if (!(cfg->gains.l2 < 1.0f)) {
        fail(&st, f, EPAC_ERR_UNSTABLE, EPAC_PARAM_L2, EPAC_CONSTRAINT_OBSERVER_L2, 1.0f);
    }
    return st;
}

/* The observer's accuracy limit dt |M(q)| <= 2 and the sampled adaptation
 * loop N_a < 1. */
static EPAC_NOINLINE epac_status_t observer_step_and_adaptation(const epac_config_f32_t *cfg,
                                                               epac_param_fault_t *f)
{
    epac_status_t st = EPAC_OK;
    const float n_obs = epac_config_observer_step_number(cfg);
    if (!(n_obs <= 2.0f)) {
        fail(&st, f, EPAC_ERR_UNSTABLE, EPAC_PARAM_DT, EPAC_CONSTRAINT_OBSERVER_STEP,
             linear_bound(cfg->dt_s, n_obs, 2.0f));
        return st;
    }
    const float n_a = epac_config_adapt_loop_number(cfg);
    if (!(n_a < 1.0f)) {
        fail(&st, f, EPAC_ERR_UNSTABLE, EPAC_PARAM_GAMMA, EPAC_CONSTRAINT_ADAPT_LOOP,
             linear_bound(cfg->gains.gamma, n_a, 1.0f));
    }
    return st;
}

epac_status_t epac_config_check_f32(const epac_config_f32_t *cfg, epac_param_fault_t *fault)
{
    EPAC_ASSERT(cfg != NULL);
    epac_status_t st = EPAC_OK;
    epac_param_fault_t f = {EPAC_PARAM_NONE, EPAC_CONSTRAINT_NONE, 0.0f};

    /* 1. every float field finite (checked first: comparisons with NaN lie) */
    for (int i = (int)EPAC_PARAM_NONE + 1; i < (int)EPAC_PARAM_COUNT && st == EPAC_OK; i++) {
        float v = 0.0f;
        if (epac_param_get_f32(cfg, (epac_param_id_t)i, &v) == EPAC_OK && !isfinite(v)) {
            fail(&st, &f, EPAC_ERR_NOT_FINITE, (epac_param_id_t)i, EPAC_CONSTRAINT_FINITE, 0.0f);
        }
    }
    if (st == EPAC_OK && (unsigned)cfg->mode >= (unsigned)EPAC_MODE_COUNT) {
        fail(&st, &f, EPAC_ERR_RANGE, EPAC_PARAM_MODE, EPAC_CONSTRAINT_MAX,
             (float)(EPAC_MODE_COUNT - 1));
    }

    /* 2. each value in its own range (the table); a value that must be > 0
     *    and is not is "not positive" (eq. (2) needs σ0, σ1, σ2 > 0; m, f_m,
     *    v_s, k, k_o, γ, dt must be > 0 too) */
    for (int i = (int)EPAC_PARAM_NONE + 1; i < (int)EPAC_PARAM_COUNT && st == EPAC_OK; i++) {
        const epac_param_info_t *info = epac_param_info((epac_param_id_t)i);
        float v = 0.0f;
        (void)epac_param_get_f32(cfg, (epac_param_id_t)i, &v);
        st = epac_param_check_value(info, v, &f);
    }

    /* 3. order */
    const epac_model_f32_t *m = &cfg->model;
    const epac_gains_f32_t *g = &cfg->gains;
    if (st == EPAC_OK && m->fs_n < m->fc_n) {
        fail(&st, &f, EPAC_ERR_ORDER, EPAC_PARAM_FS, EPAC_CONSTRAINT_FS_GE_FC, m->fc_n);
    }

    /* 4. stability (epac_params.h): A - Lc Hurwitz, sampled loop k dt <= 1,
     *    the observer's accuracy limit, the sampled adaptation loop; each
     *    failure names the parameter and the bound it sets on it */
    /* the observer's bounds (A - Lc Hurwitz, its accuracy limit) and the
     * adaptation's hold the modes that run them (epac_mode_runs_observer);
     * a mode write is validated with the whole configuration, so switching
     * to one of them over a model or gains they cannot run is refused.
     * Out of line: this function's frame is on the drive tick's deepest
     * stack path (a ParamLoad, tools/image-check) */
    const bool observer = epac_mode_runs_observer(cfg->mode);
    if (st == EPAC_OK && observer) {
        st = observer_hurwitz(cfg, &f);
    }
    if (st == EPAC_OK && g->k_per_s * cfg->dt_s > 1.0f) {
        fail(&st, &f, EPAC_ERR_UNSTABLE, EPAC_PARAM_DT, EPAC_CONSTRAINT_VELOCITY_LOOP,
             1.0f / g->k_per_s);
    }
    if (st == EPAC_OK && observer) {
        st = observer_step_and_adaptation(cfg, &f);
    }
    /* the robust mode's explicit velocity predictor, stable for l_o dt < 2
     * and kept well damped (epac_robust.h); checked in every mode, as the
     * whole tuning is, so that a later mode write meets a valid one */
    if (st == EPAC_OK && cfg->robust.lo_per_s * cfg->dt_s > 1.0f) {
        fail(&st, &f, EPAC_ERR_UNSTABLE, EPAC_PARAM_ROB_LO, EPAC_CONSTRAINT_ROBUST_PREDICTOR,
             1.0f / cfg->dt_s);
    }
    /* the sampled PI loop (epac_pi.h), checked in every mode as the robust
     * tuning is: k_i dt^2 < 4 - 2 k dt */
    const float ki_max = (4.0f - 2.0f * g->k_per_s * cfg->dt_s) / (cfg->dt_s * cfg->dt_s);
    if (st == EPAC_OK && !(g->ki_per_s2 * cfg->dt_s * cfg->dt_s <
                           4.0f - 2.0f * g->k_per_s * cfg->dt_s)) {
        fail(&st, &f, EPAC_ERR_UNSTABLE, EPAC_PARAM_KI, EPAC_CONSTRAINT_PI_LOOP, ki_max);
    }

    if (fault != NULL) {
        *fault = f;
    }
    return st;
}

epac_status_t epac_config_validate_f32(const epac_config_f32_t *cfg,
                                       epac_param_id_t *bad_param)
{
    epac_param_fault_t f;
    const epac_status_t st = epac_config_check_f32(cfg, &f);
    if (bad_param != NULL) {
        *bad_param = f.param;
    }
    return st;
}
