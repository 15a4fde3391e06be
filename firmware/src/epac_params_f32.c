/*
 * epac_params_f32.c - defaults (paper Tables 1 and 2), the parameter table and
 * the one validation function.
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
    cfg->gains.alpha_hat0 = (float)EPAC_DEFAULT_ALPHA_HAT0;   /* project choice, MODEL.md */
    /* +1: the sign the paper's error equation and Lyapunov argument need;
     * eq. (14) as printed (-1, MODEL.md) makes the observer unstable for
     * q = α̂ ρ < 6.59 1/s, i.e. in all slow motion (README, "The k_o sign") */
    cfg->gains.ko_sign = (float)EPAC_DEFAULT_KO_SIGN;
    cfg->dt_s = 1.0f / (float)EPAC_CTRL_RATE_HZ_DEFAULT;
    cfg->force_max_n = 0.0f;        /* the paper's force is unbounded */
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

static const epac_param_info_t param_table[EPAC_PARAM_COUNT] = {
    [EPAC_PARAM_NONE] = {EPAC_PARAM_NONE, NULL, NULL, NULL},
    [EPAC_PARAM_MASS] = {EPAC_PARAM_MASS, "m", "kg", "moving mass (Table 1)"},
    [EPAC_PARAM_SIGMA0] = {EPAC_PARAM_SIGMA0, "sigma0", "N/m", "bristle stiffness σ0 (Table 1)"},
    [EPAC_PARAM_SIGMA1] = {EPAC_PARAM_SIGMA1, "sigma1", "N*s/m", "bristle damping σ1 (Table 1)"},
    [EPAC_PARAM_SIGMA2] = {EPAC_PARAM_SIGMA2, "sigma2", "N*s/m", "viscous coefficient σ2 (Table 1)"},
    [EPAC_PARAM_FC] = {EPAC_PARAM_FC, "fc", "N", "Coulomb level f_m (Table 1)"},
    [EPAC_PARAM_FS] = {EPAC_PARAM_FS, "fs", "N", "static level f_M >= f_m (Table 1)"},
    [EPAC_PARAM_VS] = {EPAC_PARAM_VS, "vs", "m/s", "Stribeck velocity v_s, eq. (23)"},
    [EPAC_PARAM_KBA] = {EPAC_PARAM_KBA, "kba", "-", "z_ba/z_ss in (0,1), eq. (24)"},
    [EPAC_PARAM_L1] = {EPAC_PARAM_L1, "l1", "1/s", "observer gain L(1) (Table 2)"},
    [EPAC_PARAM_L2] = {EPAC_PARAM_L2, "l2", "-", "observer gain L(2) < 1 (Table 2)"},
    [EPAC_PARAM_K] = {EPAC_PARAM_K, "k", "1/s", "velocity error gain (Table 2)"},
    [EPAC_PARAM_KO] = {EPAC_PARAM_KO, "ko", "-", "observer injection gain k_o (Table 2)"},
    [EPAC_PARAM_GAMMA] = {EPAC_PARAM_GAMMA, "gamma", "s/m^2", "adaptation gain γ (Table 2)"},
    [EPAC_PARAM_ALPHA_HAT0] = {EPAC_PARAM_ALPHA_HAT0, "alpha_hat0", "-", "α̂ after reset"},
    [EPAC_PARAM_DT] = {EPAC_PARAM_DT, "dt", "s", "control period, k*dt <= 1"},
    [EPAC_PARAM_FORCE_MAX] = {EPAC_PARAM_FORCE_MAX, "force_max", "N", "force limit, 0 = none"},
    [EPAC_PARAM_MODE] = {EPAC_PARAM_MODE, "mode", "-", "0 adaptive, 1 viscous, 2 none, 3 robust"},
    [EPAC_PARAM_KO_SIGN] = {EPAC_PARAM_KO_SIGN, "ko_sign", "-", "k_o e_o sign in eq. (14): +1 (default, stable), -1 as printed"},
    [EPAC_PARAM_ROB_VEL_AVG] = {EPAC_PARAM_ROB_VEL_AVG, "rob_vel_avg", "-", "robust: 1 = measured v is the mean over the last period (encoder), 0 = a sample"},
    [EPAC_PARAM_ROB_LO] = {EPAC_PARAM_ROB_LO, "rob_lo", "1/s", "robust: velocity predictor gain l_o, l_o*dt <= 1"},
    [EPAC_PARAM_ROB_G_MASS] = {EPAC_PARAM_ROB_G_MASS, "rob_gm", "1/(N*m)", "robust: adaptation gain of m, 0 = fixed"},
    [EPAC_PARAM_ROB_G_SIGMA0] = {EPAC_PARAM_ROB_G_SIGMA0, "rob_gsigma0", "1/(N*m)", "robust: adaptation gain of sigma0, 0 = fixed"},
    [EPAC_PARAM_ROB_G_FC] = {EPAC_PARAM_ROB_G_FC, "rob_gfc", "1/(N*m)", "robust: adaptation gain of f_m, 0 = fixed"},
    [EPAC_PARAM_ROB_G_SIGMA1] = {EPAC_PARAM_ROB_G_SIGMA1, "rob_gsigma1", "1/(N*m)", "robust: adaptation gain of sigma1, 0 = fixed"},
    [EPAC_PARAM_ROB_G_SIGMA2] = {EPAC_PARAM_ROB_G_SIGMA2, "rob_gsigma2", "1/(N*m)", "robust: adaptation gain of sigma2, 0 = fixed"},
    [EPAC_PARAM_ROB_P_MIN] = {EPAC_PARAM_ROB_P_MIN, "rob_pmin", "-", "robust: estimates >= rob_pmin x model, in (0, 1]"},
    [EPAC_PARAM_ROB_P_MAX] = {EPAC_PARAM_ROB_P_MAX, "rob_pmax", "-", "robust: estimates <= rob_pmax x model, >= 1"},
    [EPAC_PARAM_ROB_V_ON] = {EPAC_PARAM_ROB_V_ON, "rob_von", "m/s", "robust: adaptation only while |v| >= rob_von"},
};

const epac_param_info_t *epac_param_info(epac_param_id_t id)
{
    if ((int)id <= (int)EPAC_PARAM_NONE || (int)id >= (int)EPAC_PARAM_COUNT) {
        return NULL;
    }
    return &param_table[id];
}

epac_param_id_t epac_param_find(const char *name)
{
    if (name == NULL) {
        return EPAC_PARAM_NONE;
    }
    for (int i = (int)EPAC_PARAM_NONE + 1; i < (int)EPAC_PARAM_COUNT; i++) {
        if (strcmp(param_table[i].name, name) == 0) {
            return (epac_param_id_t)i;
        }
    }
    return EPAC_PARAM_NONE;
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
};
#undef FIELD

static bool is_float_param(epac_param_id_t id)
{
    return id == EPAC_PARAM_MASS ||
           (epac_param_info(id) != NULL && param_offset[id] != 0u);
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
    if (epac_param_info(id) == NULL) {
        return EPAC_ERR_UNKNOWN_PARAM;
    }
    if (!isfinite(value)) {
        return EPAC_ERR_NOT_FINITE;
    }
    if (id == EPAC_PARAM_MODE) {
        if (value != floorf(value) || value < 0.0f ||
            value >= (float)EPAC_MODE_COUNT) {
            return EPAC_ERR_RANGE;
        }
        cfg->mode = (epac_mode_t)(int)value;
        return EPAC_OK;
    }
    memcpy((char *)cfg + param_offset[id], &value, sizeof(value));
    return EPAC_OK;
}

/* Record a failure unless an earlier one was recorded already. */
static void fail(epac_status_t *st, epac_param_id_t *bad, epac_status_t code,
                 epac_param_id_t id)
{
    if (*st == EPAC_OK) {
        *st = code;
        *bad = id;
    }
}

epac_status_t epac_config_validate_f32(const epac_config_f32_t *cfg,
                                       epac_param_id_t *bad_param)
{
    EPAC_ASSERT(cfg != NULL);
    epac_status_t st = EPAC_OK;
    epac_param_id_t bad = EPAC_PARAM_NONE;

    /* 1. every float field finite (checked first: comparisons with NaN lie) */
    for (int i = (int)EPAC_PARAM_NONE + 1; i < (int)EPAC_PARAM_COUNT; i++) {
        float v = 0.0f;
        if (epac_param_get_f32(cfg, (epac_param_id_t)i, &v) == EPAC_OK && !isfinite(v)) {
            fail(&st, &bad, EPAC_ERR_NOT_FINITE, (epac_param_id_t)i);
            break;
        }
    }
    if (st == EPAC_OK && (unsigned)cfg->mode >= (unsigned)EPAC_MODE_COUNT) {
        fail(&st, &bad, EPAC_ERR_RANGE, EPAC_PARAM_MODE);
    }

    /* 2. signs: eq. (2) needs σ0, σ1, σ2 > 0; m, f_m, v_s > 0; k, k_o, γ > 0 */
    if (st == EPAC_OK) {
        static const epac_param_id_t positive[] = {
            EPAC_PARAM_MASS, EPAC_PARAM_SIGMA0, EPAC_PARAM_SIGMA1,
            EPAC_PARAM_SIGMA2, EPAC_PARAM_FC, EPAC_PARAM_VS, EPAC_PARAM_K,
            EPAC_PARAM_KO, EPAC_PARAM_GAMMA, EPAC_PARAM_DT, EPAC_PARAM_ROB_LO,
        };
        for (size_t i = 0; i < sizeof(positive) / sizeof(positive[0]); i++) {
            float v = 0.0f;
            (void)epac_param_get_f32(cfg, positive[i], &v);
            if (!(v > 0.0f)) {
                fail(&st, &bad, EPAC_ERR_NOT_POSITIVE, positive[i]);
                break;
            }
        }
    }

    /* 3. order and ranges */
    const epac_model_f32_t *m = &cfg->model;
    const epac_gains_f32_t *g = &cfg->gains;
    if (st == EPAC_OK && m->fs_n < m->fc_n) {
        fail(&st, &bad, EPAC_ERR_ORDER, EPAC_PARAM_FS);
    }
    if (st == EPAC_OK && !(m->k_ba > 0.0f && m->k_ba < 1.0f)) {
        fail(&st, &bad, EPAC_ERR_RANGE, EPAC_PARAM_KBA);
    }
    if (st == EPAC_OK && g->ko_sign != 1.0f && g->ko_sign != -1.0f) {
        fail(&st, &bad, EPAC_ERR_RANGE, EPAC_PARAM_KO_SIGN);
    }
    if (st == EPAC_OK && cfg->force_max_n < 0.0f) {
        fail(&st, &bad, EPAC_ERR_RANGE, EPAC_PARAM_FORCE_MAX);
    }
    /* the robust mode's tuning (checked in every mode: a later mode write
     * must not reach an invalid tuning) */
    const epac_robust_gains_f32_t *r = &cfg->robust;
    if (st == EPAC_OK && r->vel_avg != 0.0f && r->vel_avg != 1.0f) {
        fail(&st, &bad, EPAC_ERR_RANGE, EPAC_PARAM_ROB_VEL_AVG);
    }
    if (st == EPAC_OK) {
        static const epac_param_id_t nonneg[] = {
            EPAC_PARAM_ROB_G_MASS, EPAC_PARAM_ROB_G_SIGMA0, EPAC_PARAM_ROB_G_FC,
            EPAC_PARAM_ROB_G_SIGMA1, EPAC_PARAM_ROB_G_SIGMA2, EPAC_PARAM_ROB_V_ON,
        };
        for (size_t i = 0; i < sizeof(nonneg) / sizeof(nonneg[0]); i++) {
            float v = 0.0f;
            (void)epac_param_get_f32(cfg, nonneg[i], &v);
            if (!(v >= 0.0f)) {
                fail(&st, &bad, EPAC_ERR_RANGE, nonneg[i]);
                break;
            }
        }
    }
    if (st == EPAC_OK && !(r->p_min > 0.0f && r->p_min <= 1.0f)) {
        fail(&st, &bad, EPAC_ERR_RANGE, EPAC_PARAM_ROB_P_MIN);
    }
    if (st == EPAC_OK && !(r->p_max >= 1.0f)) {
        fail(&st, &bad, EPAC_ERR_RANGE, EPAC_PARAM_ROB_P_MAX);
    }

    /* 4. stability: A - Lc Hurwitz (see header), sampled loop k dt <= 1 */
    if (st == EPAC_OK &&
        !(g->l1_per_s > -(m->sigma1_ns_per_m + m->sigma2_ns_per_m) / m->mass_kg)) {
        fail(&st, &bad, EPAC_ERR_UNSTABLE, EPAC_PARAM_L1);
    }
    if (st == EPAC_OK && !(g->l2 < 1.0f)) {
        fail(&st, &bad, EPAC_ERR_UNSTABLE, EPAC_PARAM_L2);
    }
    if (st == EPAC_OK && g->k_per_s * cfg->dt_s > 1.0f) {
        fail(&st, &bad, EPAC_ERR_UNSTABLE, EPAC_PARAM_DT);
    }
    /* robust mode: the explicit velocity predictor, l_o dt <= 1 */
    if (st == EPAC_OK && r->lo_per_s * cfg->dt_s > 1.0f) {
        fail(&st, &bad, EPAC_ERR_UNSTABLE, EPAC_PARAM_ROB_LO);
    }

    if (bad_param != NULL) {
        *bad_param = bad;
    }
    return st;
}
