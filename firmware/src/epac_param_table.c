/*
 * epac_param_table.c - the one table of named parameters (compensator and
 * drive), each with its one range; get/set over a whole epac_settings_t; the
 * drive settings' defaults and validation (see epac_params.h).
 */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "epac/epac_config.h"
#include "epac/epac_defaults.h"
#include "epac/epac_params.h"

/* a range [floor, max] with floor > 0: a value <= 0 is "not positive", one
 * in (0, floor) out of range.  The floors keep every value one with physical
 * meaning (a gain of 1e-38 would enable a drive that commands nothing) and
 * keep products and reciprocals of them normal floats. */
#define FLOOR EPAC_PF_POSITIVE
#define BIG 1.0e9f                 /* upper end where physics sets none */

static const epac_param_info_t comp_table[EPAC_PARAM_COUNT] = {
    [EPAC_PARAM_NONE] = {EPAC_PARAM_NONE, NULL, NULL, NULL, 0.0f, 0.0f, 0u},
    [EPAC_PARAM_MASS] = {EPAC_PARAM_MASS, "m", "kg", "moving mass (Table 1), 1 g .. 1000 t", 1.0e-3f, 1.0e6f, FLOOR},
    [EPAC_PARAM_SIGMA0] = {EPAC_PARAM_SIGMA0, "sigma0", "N/m", "bristle stiffness σ0 (Table 1), >= 1e-3",
                           1.0e-3f, BIG, FLOOR},
    [EPAC_PARAM_SIGMA1] = {EPAC_PARAM_SIGMA1, "sigma1", "N*s/m", "bristle damping σ1 (Table 1), >= 1e-6",
                           1.0e-6f, BIG, FLOOR},
    [EPAC_PARAM_SIGMA2] = {EPAC_PARAM_SIGMA2, "sigma2", "N*s/m",
                           "viscous coefficient σ2 (Table 1), >= 1e-6", 1.0e-6f, BIG, FLOOR},
    [EPAC_PARAM_FC] = {EPAC_PARAM_FC, "fc", "N", "Coulomb level f_m (Table 1), >= 1 mN", 1.0e-3f, BIG, FLOOR},
    [EPAC_PARAM_FS] = {EPAC_PARAM_FS, "fs", "N", "static level f_M >= f_m (Table 1)",
                       0.0f, BIG, 0u},
    [EPAC_PARAM_VS] = {EPAC_PARAM_VS, "vs", "m/s", "Stribeck velocity v_s, eq. (23), 1 um/s .. 1 km/s",
                       1.0e-6f, 1.0e3f, FLOOR},
    [EPAC_PARAM_KBA] = {EPAC_PARAM_KBA, "kba", "-", "z_ba/z_ss in (0,1), eq. (24)", 0.0f, 1.0f,
                        EPAC_PF_MIN_EXCL | EPAC_PF_MAX_EXCL},
    [EPAC_PARAM_L1] = {EPAC_PARAM_L1, "l1", "1/s", "observer gain L(1) (Table 2)",
                       -1.0e6f, 1.0e6f, 0u},
    [EPAC_PARAM_L2] = {EPAC_PARAM_L2, "l2", "-", "observer gain L(2) < 1 (Table 2)",
                       -1.0e6f, 1.0e6f, 0u},
    [EPAC_PARAM_K] = {EPAC_PARAM_K, "k", "1/s", "velocity error gain (Table 2), >= 0.1 (a 10 s time constant)",
                     0.1f, 1.0e6f, FLOOR},
    [EPAC_PARAM_KO] = {EPAC_PARAM_KO, "ko", "-", "observer injection gain k_o (Table 2), >= 1e-6",
                       1.0e-6f, 1.0e6f, FLOOR},
    [EPAC_PARAM_GAMMA] = {EPAC_PARAM_GAMMA, "gamma", "s/m^2", "adaptation gain γ (Table 2), >= 1e-9",
                          1.0e-9f, BIG, FLOOR},
    [EPAC_PARAM_ALPHA_HAT0] = {EPAC_PARAM_ALPHA_HAT0, "alpha_hat0", "-", "α̂ after reset",
                               -100.0f, 100.0f, 0u},
    [EPAC_PARAM_DT] = {EPAC_PARAM_DT, "dt", "s", "control period (the port's timer), k*dt <= 1",
                       1.0e-5f, 0.1f, EPAC_PF_READ_ONLY | EPAC_PF_POSITIVE},
    [EPAC_PARAM_FORCE_MAX] = {EPAC_PARAM_FORCE_MAX, "force_max", "N",
                              "force limit, 0 = none, else 1e-3..1e7", 1.0e-3f, 1.0e7f,
                              EPAC_PF_ZERO_OFF},
    [EPAC_PARAM_MODE] = {EPAC_PARAM_MODE, "mode", "-",
                         "0 adaptive, 1 viscous, 2 none, 3 robust, 4 pi, 5 force", 0.0f,
                         (float)(EPAC_MODE_COUNT - 1), EPAC_PF_INTEGER},
    [EPAC_PARAM_KO_SIGN] = {EPAC_PARAM_KO_SIGN, "ko_sign", "-",
                            "k_o e_o sign in eq. (14): +1 (default, stable), -1 as printed",
                            -1.0f, 1.0f, EPAC_PF_SIGN},
    [EPAC_PARAM_V_MAX] = {EPAC_PARAM_V_MAX, "v_max", "m/s",
                          "velocity limit, 0 = none: set-points beyond refused, 1.25x faults",
                          1.0e-3f, 1000.0f, EPAC_PF_ZERO_OFF},
    /* the robust mode's tuning (epac_robust.h); every mode checks it */
    [EPAC_PARAM_ROB_VEL_AVG] = {EPAC_PARAM_ROB_VEL_AVG, "rob_vel_avg", "-",
                                "robust: measured v is 0 = a sample, 1 = the mean over the last period (encoder count difference), 2 = as the port says",
                                0.0f, 2.0f, EPAC_PF_INTEGER},
    [EPAC_PARAM_ROB_LO] = {EPAC_PARAM_ROB_LO, "rob_lo", "1/s",
                           "robust: velocity predictor gain l_o, l_o*dt <= 1, >= 1e-3",
                           1.0e-3f, 1.0e6f, FLOOR},
    [EPAC_PARAM_ROB_G_MASS] = {EPAC_PARAM_ROB_G_MASS, "rob_gm", "1/(N*m)",
                               "robust: adaptation gain of m, 0 = fixed", 0.0f, BIG, 0u},
    [EPAC_PARAM_ROB_G_SIGMA0] = {EPAC_PARAM_ROB_G_SIGMA0, "rob_gsigma0", "1/(N*m)",
                                 "robust: adaptation gain of sigma0, 0 = fixed", 0.0f, BIG, 0u},
    [EPAC_PARAM_ROB_G_FC] = {EPAC_PARAM_ROB_G_FC, "rob_gfc", "1/(N*m)",
                             "robust: adaptation gain of f_m, 0 = fixed", 0.0f, BIG, 0u},
    [EPAC_PARAM_ROB_G_SIGMA1] = {EPAC_PARAM_ROB_G_SIGMA1, "rob_gsigma1", "1/(N*m)",
                                 "robust: adaptation gain of sigma1, 0 = fixed", 0.0f, BIG, 0u},
    [EPAC_PARAM_ROB_G_SIGMA2] = {EPAC_PARAM_ROB_G_SIGMA2, "rob_gsigma2", "1/(N*m)",
                                 "robust: adaptation gain of sigma2, 0 = fixed", 0.0f, BIG, 0u},
    [EPAC_PARAM_ROB_P_MIN] = {EPAC_PARAM_ROB_P_MIN, "rob_pmin", "-",
                              "robust: estimates >= rob_pmin x model, in (0, 1]", 0.0f, 1.0f,
                              EPAC_PF_MIN_EXCL},
    [EPAC_PARAM_ROB_P_MAX] = {EPAC_PARAM_ROB_P_MAX, "rob_pmax", "-",
                              "robust: estimates <= rob_pmax x model, 1..1e6", 1.0f, 1.0e6f, 0u},
    [EPAC_PARAM_ROB_V_ON] = {EPAC_PARAM_ROB_V_ON, "rob_von", "m/s",
                             "robust: adaptation only while |v| >= rob_von", 0.0f, 1000.0f, 0u},
    [EPAC_PARAM_KI] = {EPAC_PARAM_KI, "ki", "1/s^2",
                       "PI integral gain k_i, 0 = none; ki*dt^2 < 4 - 2*k*dt", 0.0f, 1.0e9f, 0u},
};

static const epac_param_info_t drive_table[EPAC_PARAM_DRIVE_END - EPAC_PARAM_DRIVE_FIRST] = {
    [EPAC_PARAM_WATCHDOG_MS - EPAC_PARAM_DRIVE_FIRST] = {
        EPAC_PARAM_WATCHDOG_MS, "watchdog_ms", "ms",
        "SetVelocity watchdog while enabled, 0 = off, else 1..60000", 1.0f, 60000.0f,
        EPAC_PF_DRIVE | EPAC_PF_INTEGER | EPAC_PF_ZERO_OFF},
    [EPAC_PARAM_TELEMETRY_HZ - EPAC_PARAM_DRIVE_FIRST] = {
        EPAC_PARAM_TELEMETRY_HZ, "telemetry_hz", "Hz",
        "telemetry rate, 0 = off, else 0.01 .. the control rate", 0.01f, 1.0e5f,
        EPAC_PF_DRIVE | EPAC_PF_ZERO_OFF},
    [EPAC_PARAM_HEARTBEAT_MS - EPAC_PARAM_DRIVE_FIRST] = {
        EPAC_PARAM_HEARTBEAT_MS, "heartbeat_ms", "ms", "heartbeat period, 10..10000",
        10.0f, 10000.0f, EPAC_PF_DRIVE | EPAC_PF_INTEGER},
    [EPAC_PARAM_NODE_ID - EPAC_PARAM_DRIVE_FIRST] = {
        EPAC_PARAM_NODE_ID, "node_id", "-", "CAN node id 1..62 (63 is the broadcast)",
        1.0f, 62.0f, EPAC_PF_DRIVE | EPAC_PF_INTEGER | EPAC_PF_READ_ONLY},
    [EPAC_PARAM_A_MAX - EPAC_PARAM_DRIVE_FIRST] = {
        EPAC_PARAM_A_MAX, "a_max", "m/s^2",
        "set-point acceleration limit, 0 = none, else 1e-3..1e6", 1.0e-3f, 1.0e6f,
        EPAC_PF_DRIVE | EPAC_PF_ZERO_OFF},
    [EPAC_PARAM_STOP_CAT - EPAC_PARAM_DRIVE_FIRST] = {
        EPAC_PARAM_STOP_CAT, "stop_cat", "-",
        "stop category: 1 decelerate to standstill then cut, 0 cut at once", 0.0f, 1.0f,
        EPAC_PF_DRIVE | EPAC_PF_INTEGER},
    [EPAC_PARAM_POS_MIN - EPAC_PARAM_DRIVE_FIRST] = {
        EPAC_PARAM_POS_MIN, "pos_min", "m", "travel limit, low end; off while pos_min >= pos_max",
        -1.0e6f, 1.0e6f, EPAC_PF_DRIVE},
    [EPAC_PARAM_POS_MAX - EPAC_PARAM_DRIVE_FIRST] = {
        EPAC_PARAM_POS_MAX, "pos_max", "m", "travel limit, high end; off while pos_min >= pos_max",
        -1.0e6f, 1.0e6f, EPAC_PF_DRIVE},
    [EPAC_PARAM_ENC_RES - EPAC_PARAM_DRIVE_FIRST] = {
        EPAC_PARAM_ENC_RES, "enc_res", "m/count", "board: encoder resolution, 1e-9..1e-2",
        1.0e-9f, 1.0e-2f, EPAC_PF_DRIVE | EPAC_PF_BOARD | EPAC_PF_POSITIVE},
    [EPAC_PARAM_ENC_DIR - EPAC_PARAM_DRIVE_FIRST] = {
        EPAC_PARAM_ENC_DIR, "enc_dir", "-",
        "board: encoder direction, +1 counts up with positive force, -1 reversed",
        -1.0f, 1.0f, EPAC_PF_DRIVE | EPAC_PF_BOARD | EPAC_PF_SIGN},
    [EPAC_PARAM_AMP_N_PER_V - EPAC_PARAM_DRIVE_FIRST] = {
        EPAC_PARAM_AMP_N_PER_V, "amp_n_per_v", "N/V",
        "board: amplifier scale, force per volt of the port's output, 1e-3..1e7", 1.0e-3f, 1.0e7f,
        EPAC_PF_DRIVE | EPAC_PF_BOARD | EPAC_PF_POSITIVE},
    [EPAC_PARAM_AMP_OFFSET_V - EPAC_PARAM_DRIVE_FIRST] = {
        EPAC_PARAM_AMP_OFFSET_V, "amp_offset_v", "V", "board: the port's output for 0 N, -100..100",
        -100.0f, 100.0f, EPAC_PF_DRIVE | EPAC_PF_BOARD},
    [EPAC_PARAM_ENABLE_ACTIVE_HIGH - EPAC_PARAM_DRIVE_FIRST] = {
        EPAC_PARAM_ENABLE_ACTIVE_HIGH, "enable_active_high", "-",
        "board: amplifier enable polarity, 1 active high, 0 active low", 0.0f, 1.0f,
        EPAC_PF_DRIVE | EPAC_PF_BOARD | EPAC_PF_INTEGER},
};

#undef FLOOR
#undef BIG

void epac_drive_config_default(epac_drive_config_t *dcfg)
{
    EPAC_ASSERT(dcfg != NULL);
    dcfg->node_id = (uint8_t)EPAC_DEFAULT_NODE_ID;
    dcfg->watchdog_ms = (uint32_t)EPAC_DEFAULT_WATCHDOG_MS;
    dcfg->heartbeat_ms = (uint32_t)EPAC_DEFAULT_HEARTBEAT_MS;
    dcfg->telemetry_hz = (float)EPAC_DEFAULT_TELEMETRY_HZ;
    dcfg->a_max_m_per_s2 = (float)EPAC_DEFAULT_A_MAX;
    dcfg->stop_cat = (float)EPAC_DEFAULT_STOP_CAT;
    dcfg->pos_min_m = (float)EPAC_DEFAULT_POS_MIN;
    dcfg->pos_max_m = (float)EPAC_DEFAULT_POS_MAX;
    dcfg->board.enc_res_m = (float)EPAC_DEFAULT_ENC_RES;
    dcfg->board.enc_dir = (float)EPAC_DEFAULT_ENC_DIR;
    dcfg->board.amp_n_per_v = (float)EPAC_DEFAULT_AMP_N_PER_V;
    dcfg->board.amp_offset_v = (float)EPAC_DEFAULT_AMP_OFFSET_V;
    dcfg->board.enable_active_high = (float)EPAC_DEFAULT_ENABLE_ACTIVE_HIGH;
}

void epac_settings_default(epac_settings_t *s)
{
    EPAC_ASSERT(s != NULL);
    epac_config_default_f32(&s->comp);
    epac_drive_config_default(&s->drive);
}

const epac_param_info_t *epac_param_info(epac_param_id_t id)
{
    const int i = (int)id;
    if (i > (int)EPAC_PARAM_NONE && i < (int)EPAC_PARAM_COUNT) {
        return &comp_table[i];
    }
    if (i >= (int)EPAC_PARAM_DRIVE_FIRST && i < (int)EPAC_PARAM_DRIVE_END) {
        return &drive_table[i - (int)EPAC_PARAM_DRIVE_FIRST];
    }
    return NULL;
}

epac_param_id_t epac_param_find(const char *name)
{
    if (name == NULL) {
        return EPAC_PARAM_NONE;
    }
    for (int i = 1; i < (int)EPAC_PARAM_DRIVE_END; i++) {
        const epac_param_info_t *info = epac_param_info((epac_param_id_t)i);
        if (info != NULL && strcmp(info->name, name) == 0) {
            return (epac_param_id_t)i;
        }
    }
    return EPAC_PARAM_NONE;
}

bool epac_param_in_range(const epac_param_info_t *info, float value)
{
    EPAC_ASSERT(info != NULL);
    if (!isfinite(value)) {
        return false;
    }
    if ((info->flags & EPAC_PF_ZERO_OFF) != 0u && value == 0.0f) {
        return true;
    }
    if ((info->flags & EPAC_PF_SIGN) != 0u) {
        return value == 1.0f || value == -1.0f;
    }
    if ((info->flags & EPAC_PF_INTEGER) != 0u && value != floorf(value)) {
        return false;
    }
    const bool lo_ok = ((info->flags & EPAC_PF_MIN_EXCL) != 0u) ? (value > info->min)
                                                                 : (value >= info->min);
    const bool hi_ok = ((info->flags & EPAC_PF_MAX_EXCL) != 0u) ? (value < info->max)
                                                                 : (value <= info->max);
    return lo_ok && hi_ok;
}

static bool is_drive_param(epac_param_id_t id)
{
    return (int)id >= (int)EPAC_PARAM_DRIVE_FIRST && (int)id < (int)EPAC_PARAM_DRIVE_END;
}

epac_status_t epac_drive_config_get(const epac_drive_config_t *d, epac_param_id_t id,
                                    float *value)
{
    EPAC_ASSERT(d != NULL && value != NULL);
    switch (id) {
    case EPAC_PARAM_WATCHDOG_MS:  *value = (float)d->watchdog_ms; break;
    case EPAC_PARAM_TELEMETRY_HZ: *value = d->telemetry_hz; break;
    case EPAC_PARAM_HEARTBEAT_MS: *value = (float)d->heartbeat_ms; break;
    case EPAC_PARAM_NODE_ID:      *value = (float)d->node_id; break;
    case EPAC_PARAM_A_MAX:        *value = d->a_max_m_per_s2; break;
    case EPAC_PARAM_STOP_CAT:     *value = d->stop_cat; break;
    case EPAC_PARAM_POS_MIN:      *value = d->pos_min_m; break;
    case EPAC_PARAM_POS_MAX:      *value = d->pos_max_m; break;
    case EPAC_PARAM_ENC_RES:      *value = d->board.enc_res_m; break;
    case EPAC_PARAM_ENC_DIR:      *value = d->board.enc_dir; break;
    case EPAC_PARAM_AMP_N_PER_V:  *value = d->board.amp_n_per_v; break;
    case EPAC_PARAM_AMP_OFFSET_V: *value = d->board.amp_offset_v; break;
    case EPAC_PARAM_ENABLE_ACTIVE_HIGH: *value = d->board.enable_active_high; break;
    default:                      return EPAC_ERR_UNKNOWN_PARAM;
    }
    return EPAC_OK;
}

epac_status_t epac_settings_get(const epac_settings_t *s, epac_param_id_t id, float *value)
{
    EPAC_ASSERT(s != NULL && value != NULL);
    if (!is_drive_param(id)) {
        return epac_param_get_f32(&s->comp, id, value);
    }
    return epac_drive_config_get(&s->drive, id, value);
}

epac_status_t epac_settings_set(epac_settings_t *s, epac_param_id_t id, float value)
{
    EPAC_ASSERT(s != NULL);
    if (!is_drive_param(id)) {
        return epac_param_set_f32(&s->comp, id, value);
    }
    const epac_param_info_t *info = epac_param_info(id);
    if (!isfinite(value)) {
        return EPAC_ERR_NOT_FINITE;
    }
    if (!epac_param_in_range(info, value)) {
        return EPAC_ERR_RANGE;
    }
    /* in range, so whole numbers convert exactly */
    epac_drive_config_t *d = &s->drive;
    switch (id) {
    case EPAC_PARAM_WATCHDOG_MS:  d->watchdog_ms = (uint32_t)value; break;
    case EPAC_PARAM_TELEMETRY_HZ: d->telemetry_hz = value; break;
    case EPAC_PARAM_HEARTBEAT_MS: d->heartbeat_ms = (uint32_t)value; break;
    case EPAC_PARAM_NODE_ID:      d->node_id = (uint8_t)value; break;
    case EPAC_PARAM_A_MAX:        d->a_max_m_per_s2 = value; break;
    case EPAC_PARAM_STOP_CAT:     d->stop_cat = value; break;
    case EPAC_PARAM_POS_MIN:      d->pos_min_m = value; break;
    case EPAC_PARAM_POS_MAX:      d->pos_max_m = value; break;
    case EPAC_PARAM_ENC_RES:      d->board.enc_res_m = value; break;
    case EPAC_PARAM_ENC_DIR:      d->board.enc_dir = value; break;
    case EPAC_PARAM_AMP_N_PER_V:  d->board.amp_n_per_v = value; break;
    case EPAC_PARAM_AMP_OFFSET_V: d->board.amp_offset_v = value; break;
    case EPAC_PARAM_ENABLE_ACTIVE_HIGH: d->board.enable_active_high = value; break;
    default:                      return EPAC_ERR_UNKNOWN_PARAM;
    }
    return EPAC_OK;
}

epac_status_t epac_drive_config_check(const epac_drive_config_t *dcfg, float dt_s,
                                     epac_param_fault_t *fault)
{
    EPAC_ASSERT(dcfg != NULL);
    epac_status_t st = EPAC_OK;
    epac_param_fault_t f = {EPAC_PARAM_NONE, EPAC_CONSTRAINT_NONE, 0.0f};
    for (int i = (int)EPAC_PARAM_DRIVE_FIRST; i < (int)EPAC_PARAM_DRIVE_END && st == EPAC_OK; i++) {
        float v = 0.0f;
        (void)epac_drive_config_get(dcfg, (epac_param_id_t)i, &v);
        st = epac_param_check_value(epac_param_info((epac_param_id_t)i), v, &f);
    }
    /* at most one telemetry sample per control period */
    if (st == EPAC_OK && !(dcfg->telemetry_hz * dt_s <= 1.0f + 1.0e-6f)) {
        st = EPAC_ERR_RANGE;
        f = (epac_param_fault_t){EPAC_PARAM_TELEMETRY_HZ, EPAC_CONSTRAINT_TELEMETRY_RATE,
                                 1.0f / dt_s};
    }
    if (fault != NULL) {
        *fault = f;
    }
    return st;
}

epac_status_t epac_drive_config_validate(const epac_drive_config_t *dcfg, float dt_s,
                                         epac_param_id_t *bad_param)
{
    epac_param_fault_t f;
    const epac_status_t st = epac_drive_config_check(dcfg, dt_s, &f);
    if (bad_param != NULL) {
        *bad_param = f.param;
    }
    return st;
}

epac_status_t epac_settings_check(const epac_settings_t *s, epac_param_fault_t *fault)
{
    EPAC_ASSERT(s != NULL);
    epac_param_fault_t f;
    epac_status_t st = epac_config_check_f32(&s->comp, &f);
    if (st == EPAC_OK) {
        st = epac_drive_config_check(&s->drive, s->comp.dt_s, &f);
    }
    /* a stop of category 1 and the travel limits brake at a_max or within
     * the force limit: with both off there is no deceleration to brake at */
    const bool decel = s->drive.a_max_m_per_s2 > 0.0f || s->comp.force_max_n > 0.0f;
    if (st == EPAC_OK && !decel && s->drive.stop_cat == EPAC_STOP_CAT1) {
        st = EPAC_ERR_RANGE;
        f = (epac_param_fault_t){EPAC_PARAM_STOP_CAT, EPAC_CONSTRAINT_BRAKE, EPAC_STOP_CAT0};
    } else if (st == EPAC_OK && !decel && s->drive.pos_min_m < s->drive.pos_max_m) {
        st = EPAC_ERR_RANGE;
        f = (epac_param_fault_t){EPAC_PARAM_POS_MAX, EPAC_CONSTRAINT_BRAKE, s->drive.pos_min_m};
    }
    if (fault != NULL) {
        *fault = f;
    }
    return st;
}

epac_status_t epac_settings_validate(const epac_settings_t *s, epac_param_id_t *bad_param)
{
    epac_param_fault_t f;
    const epac_status_t st = epac_settings_check(s, &f);
    if (bad_param != NULL) {
        *bad_param = f.param;
    }
    return st;
}
