/*
 * epac_params.h - runtime configuration of the compensator: the model the
 * controller believes in (Table 1 of the paper), the gains (Table 2), the
 * sample period, the optional force limit and the controller mode; one
 * validation function; a table of named parameters used by every front end
 * (SIL --set, CAN parameter read/write, help texts).
 *
 * A config is plain data owned by the caller.  It is validated once, when a
 * module is initialised from it; the modules never re-check it per step.
 */
#ifndef EPAC_PARAMS_H
#define EPAC_PARAMS_H

#include <stdint.h>
#include <stdbool.h>
#include "epac/epac_status.h"

/** Control law: eq. (16), two baselines, and the robust mode. */
typedef enum {
    EPAC_MODE_ADAPTIVE = 0, /**< eq. (16): full computed-force compensator */
    EPAC_MODE_VISCOUS = 1,  /**< m(v̇_d - k ṽ) + (σ1+σ2) v only */
    EPAC_MODE_NONE = 2,     /**< m(v̇_d - k ṽ) alone: no friction feed-forward */
    EPAC_MODE_ROBUST = 3,   /**< certainty-equivalence α(ẑ, v), projected
                                 parameter adaptation, hold-aware
                                 feed-forward (epac_robust.h) */
    EPAC_MODE_COUNT
} epac_mode_t;

/** The friction/rigid-body model the compensator uses (paper Table 1). */
typedef struct {
    float mass_kg;          /**< m, moving mass [kg] */
    float sigma0_n_per_m;   /**< σ0, bristle stiffness [N/m] */
    float sigma1_ns_per_m;  /**< σ1, bristle damping [N s/m] */
    float sigma2_ns_per_m;  /**< σ2, viscous coefficient [N s/m] */
    float fc_n;             /**< f_m, Coulomb friction level [N] */
    float fs_n;             /**< f_M, static (break-away) level [N], >= f_m */
    float vs_m_per_s;       /**< v_s, Stribeck velocity [m/s], eq. (23) */
    float k_ba;             /**< z_ba / z_ss, eq. (24) [-], in (0, 1) */
} epac_model_f32_t;

/** Observer, controller and adaptation gains (paper Table 2). */
typedef struct {
    float l1_per_s;         /**< L(1), observer gain on e_o into v̂ [1/s] */
    float l2;               /**< L(2), observer gain on e_o into ẑ [-] */
    float k_per_s;          /**< k, velocity error gain [1/s] */
    float ko;               /**< k_o, observer nonlinear injection gain [-] */
    float gamma;            /**< γ, adaptation gain [s/m^2] */
    float alpha_hat0;       /**< α̂ after init/reset [-] (project choice: 0) */
    float ko_sign;          /**< sign of the k_o e_o injection in eq. (14) [-]:
                                 +1 (default) as the paper's error equation
                                 and Lyapunov argument need, -1 as printed
                                 (MODEL.md); see README "The k_o sign" */
} epac_gains_f32_t;

/** Tuning of the robust mode (epac_robust.h); the other modes ignore it. */
typedef struct {
    float vel_avg;          /**< 1: the measured velocity is the mean over the
                                 last period (an encoder's count difference),
                                 0: a sample at the tick [-] */
    float lo_per_s;         /**< l_o, gain of the velocity predictor whose
                                 error e_o drives the adaptation [1/s] */
    float g_mass;           /**< adaptation gain of m [1/(N m)] */
    float g_sigma0;         /**< adaptation gain of σ0 [1/(N m)] */
    float g_fc;             /**< adaptation gain of f_m [1/(N m)] */
    float g_sigma1;         /**< adaptation gain of σ1 [1/(N m)] */
    float g_sigma2;         /**< adaptation gain of σ2 [1/(N m)] */
    float p_min;            /**< lower end of every parameter's projection
                                 box, relative to the model [-], in (0, 1] */
    float p_max;            /**< upper end, relative [-], >= 1 */
    float v_on_m_per_s;     /**< adaptation runs only while |v| >= v_on [m/s] */
} epac_robust_gains_f32_t;

/** Everything the compensator needs. */
typedef struct {
    epac_model_f32_t model; /**< friction and mass model */
    epac_gains_f32_t gains; /**< observer/controller/adaptation gains */
    epac_robust_gains_f32_t robust; /**< robust-mode tuning */
    float dt_s;             /**< nominal control period [s] (1/rate) */
    float force_max_n;      /**< |u| limit [N]; 0 = no limit (as in the paper) */
    epac_mode_t mode;       /**< control law */
} epac_config_f32_t;

/** Fill cfg with the paper's Tables 1 and 2, v_s = 1e-3 m/s, k_ba = 0.7169,
 *  1 kHz, no force limit, adaptive mode, the robust mode's default tuning
 *  (EPAC_DEFAULT_ROB_* in epac_defaults.h). */
void epac_config_default_f32(epac_config_f32_t *cfg);

/** Named parameters.  The numeric ids are part of the CAN protocol: append
 *  new ones, never renumber. */
typedef enum {
    EPAC_PARAM_NONE = 0,
    EPAC_PARAM_MASS = 1,
    EPAC_PARAM_SIGMA0 = 2,
    EPAC_PARAM_SIGMA1 = 3,
    EPAC_PARAM_SIGMA2 = 4,
    EPAC_PARAM_FC = 5,
    EPAC_PARAM_FS = 6,
    EPAC_PARAM_VS = 7,
    EPAC_PARAM_KBA = 8,
    EPAC_PARAM_L1 = 9,
    EPAC_PARAM_L2 = 10,
    EPAC_PARAM_K = 11,
    EPAC_PARAM_KO = 12,
    EPAC_PARAM_GAMMA = 13,
    EPAC_PARAM_ALPHA_HAT0 = 14,
    EPAC_PARAM_DT = 15,
    EPAC_PARAM_FORCE_MAX = 16,
    EPAC_PARAM_MODE = 17,
    EPAC_PARAM_KO_SIGN = 18,
    EPAC_PARAM_ROB_VEL_AVG = 19,
    EPAC_PARAM_ROB_LO = 20,
    EPAC_PARAM_ROB_G_MASS = 21,
    EPAC_PARAM_ROB_G_SIGMA0 = 22,
    EPAC_PARAM_ROB_G_FC = 23,
    EPAC_PARAM_ROB_G_SIGMA1 = 24,
    EPAC_PARAM_ROB_G_SIGMA2 = 25,
    EPAC_PARAM_ROB_P_MIN = 26,
    EPAC_PARAM_ROB_P_MAX = 27,
    EPAC_PARAM_ROB_V_ON = 28,
    EPAC_PARAM_COUNT
} epac_param_id_t;

/** Description of one parameter. */
typedef struct {
    epac_param_id_t id;     /**< numeric id (CAN) */
    const char *name;       /**< short name used by --set and the tools */
    const char *unit;       /**< SI unit ("kg", "N/m", "-") */
    const char *doc;        /**< one line: what it is, where it comes from */
} epac_param_info_t;

/** Table entry for id, or NULL when id is not a parameter. */
const epac_param_info_t *epac_param_info(epac_param_id_t id);

/** Id of the parameter called name, or EPAC_PARAM_NONE. */
epac_param_id_t epac_param_find(const char *name);

/** Read parameter id of cfg into *value (mode as 0/1/2/3). */
epac_status_t epac_param_get_f32(const epac_config_f32_t *cfg,
                                 epac_param_id_t id, float *value);

/** Write value into parameter id of cfg.  Only the single value is checked
 *  here (finite; mode an integer 0..3); run epac_config_validate_f32 on the
 *  whole config before using it, since limits couple fields (f_M >= f_m). */
epac_status_t epac_param_set_f32(epac_config_f32_t *cfg, epac_param_id_t id,
                                 float value);

/**
 * Validate a whole config.  Returns EPAC_OK, or the first problem found with
 * *bad_param naming the field (bad_param may be NULL):
 *  - EPAC_ERR_NOT_FINITE   any field NaN or Inf;
 *  - EPAC_ERR_NOT_POSITIVE m, σ0, σ1, σ2, f_m, v_s, k, k_o, γ or dt <= 0;
 *  - EPAC_ERR_ORDER        f_M < f_m (names fs);
 *  - EPAC_ERR_RANGE        k_ba outside (0, 1), force_max < 0, mode unknown,
 *                          ko_sign not exactly -1 or +1; robust mode:
 *                          rob_vel_avg not exactly 0 or 1, a rob_g* < 0,
 *                          rob_pmin outside (0, 1], rob_pmax < 1, rob_von < 0;
 *  - EPAC_ERR_NOT_POSITIVE also rob_lo <= 0;
 *  - EPAC_ERR_UNSTABLE     L makes A - Lc non-Hurwitz (names l1 or l2), or
 *                          k*dt > 1, too slow a rate for the gain (names dt),
 *                          or rob_lo*dt > 1 (names rob_lo).
 * With A - Lc = [[-(σ1+σ2)/m - l1, -σ0/m], [1 - l2, 0]] Hurwitz means trace < 0
 * and det = σ0 (1 - l2) / m > 0, i.e. l1 > -(σ1+σ2)/m and l2 < 1.
 */
epac_status_t epac_config_validate_f32(const epac_config_f32_t *cfg,
                                       epac_param_id_t *bad_param);

#endif /* EPAC_PARAMS_H */
