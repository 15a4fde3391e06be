/*
 * epac_params.h - everything a user can set, in one table: the compensator's
 * config (the model the controller believes in, Table 1 of the paper; the
 * gains, Table 2; the sample period, the force and velocity limits, the
 * controller mode) and the drive's settings (node id, watchdog, heartbeat,
 * telemetry).  Every front end goes through it: the SIL's --set, the CAN
 * ParamRead/ParamWrite, the help texts, the tools.
 *
 * A setting has ONE range, in the table (epac_param_info), checked by
 * epac_param_in_range(); epac_settings_set() checks a single value with it and
 * epac_settings_validate() checks every value with it plus the couplings
 * between values (f_M >= f_m, the stability bounds).  A config is plain data
 * owned by the caller; it is validated once, when a module is initialised
 * from it, and the modules never re-check it per step.
 */
#ifndef EPAC_PARAMS_H
#define EPAC_PARAMS_H

#include <stdint.h>
#include <stdbool.h>
#include "epac/epac_status.h"

/** Control law: eq. (16), three baselines (the PI loop among them), the
 *  robust mode, and the force set-point mode. */
typedef enum {
    EPAC_MODE_ADAPTIVE = 0, /**< eq. (16): full computed-force compensator */
    EPAC_MODE_VISCOUS = 1,  /**< m(v̇_d - k ṽ) + (σ1+σ2) v only */
    EPAC_MODE_NONE = 2,     /**< m(v̇_d - k ṽ) alone: no friction feed-forward */
    EPAC_MODE_ROBUST = 3,   /**< certainty-equivalence α(ẑ, v), projected
                                 parameter adaptation, hold-aware
                                 feed-forward (epac_robust.h) */
    EPAC_MODE_PI = 4,       /**< m(v̇_d - k ṽ - k_i ∫ṽ): the PI velocity loop
                                 drives ship, no friction model (epac_pi.h) */
    EPAC_MODE_FORCE = 5,    /**< u = f_d, the master's force set-point
                                 (SetForce), within the force limit; the
                                 drive's stops run the PI law on their ramp
                                 (epac_pi.h, docs/axis.md "The force mode") */
    EPAC_MODE_COUNT
} epac_mode_t;

/** The modes that run the paper's observer (eq. 14) and adaptation
 *  (eq. 17): adaptive, viscous and none (the last two for their estimates,
 *  whose divergence would reset the step to 0 N).  Only these are held to
 *  the observer's bounds (A - Lc Hurwitz, the accuracy limit) and the
 *  sampled adaptation loop (epac_config_validate_f32): the robust mode integrates its bristle
 *  model with an L-stable step (epac_robust.h) and the PI and force modes
 *  have none, so a model with bristles too stiff for the explicit observer
 *  at dt runs there, and a write of one of these three modes over it is
 *  refused. */
static inline bool epac_mode_runs_observer(epac_mode_t mode)
{
    return mode == EPAC_MODE_ADAPTIVE || mode == EPAC_MODE_VISCOUS || mode == EPAC_MODE_NONE;
}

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
    float ki_per_s2;        /**< k_i, integral gain of the PI mode [1/s^2]
                                 (epac_pi.h) */
    float ko_sign;          /**< sign of the k_o e_o injection in eq. (14) [-]:
                                 +1 (default) as the paper's error equation
                                 and Lyapunov argument need, -1 as printed;
                                 see docs/firmware.md "The k_o sign" */
} epac_gains_f32_t;

/** rob_vel_avg's "as the port says": the application (epac_app_init)
 *  replaces it by 1 or 0 from epac_hal_encoder_velocity_is_mean; a
 *  compensator built without the application takes it as 0 (a sample). */
#define EPAC_ROB_VEL_AVG_AUTO 2.0f

/** Tuning of the robust mode (epac_robust.h); the other modes ignore it. */
typedef struct {
    float vel_avg;          /**< 1: the measured velocity is the mean over the
                                 last period (an encoder's count difference),
                                 0: a sample at the tick, 2
                                 (EPAC_ROB_VEL_AVG_AUTO): as the port says
                                 (epac_hal_encoder_velocity_is_mean) [-] */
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
    float v_max_m_per_s;    /**< velocity limit V_M [m/s]: set-points beyond it
                                 are refused, |v| beyond EPAC_OVERSPEED_FACTOR
                                 times it faults the drive, and the stability
                                 bounds of validation assume |v| <= it;
                                 0 = no limit (as in the paper; the bounds
                                 then assume EPAC_V_UNLIMITED_M_PER_S) */
    epac_mode_t mode;       /**< control law */
} epac_config_f32_t;

/** The board's own settings, which the drive keeps, validates, persists and
 *  hands to the port (epac_hal_board_configure): what differs from one
 *  encoder or amplifier to the next. */
typedef struct {
    float enc_res_m;        /**< encoder resolution [m/count], > 0 */
    float enc_dir;          /**< +1: counts rise with positive force, -1: the
                                 encoder is mounted the other way [-] */
    float amp_n_per_v;      /**< amplifier scale, force per volt of its
                                 command input as the port drives it [N/V], > 0 */
    float amp_offset_v;     /**< the port's output voltage for 0 N [V] */
    float enable_active_high; /**< 1: the amplifier's enable is active high,
                                   0: active low [-] */
} epac_board_config_t;

/** Stop categories (IEC 60204-1), the parameter stop_cat. */
#define EPAC_STOP_CAT0 0.0f     /**< cut the force at once */
#define EPAC_STOP_CAT1 1.0f     /**< decelerate within the force limit to
                                     standstill, then cut the force */

/** Drive settings besides the compensator config. */
typedef struct {
    uint8_t node_id;        /**< CAN node id, 1..62 */
    uint32_t watchdog_ms;   /**< SetVelocity (SetForce in the force mode) timeout
                                 while enabled [ms], 0 = off */
    uint32_t heartbeat_ms;  /**< heartbeat period [ms] */
    float telemetry_hz;     /**< telemetry rate [Hz], 0 = off, at most 1/dt */
    float a_max_m_per_s2;   /**< acceleration limit of the set-point in use
                                 [m/s^2], 0 = none (as in the paper) */
    float stop_cat;         /**< how Disable, EmergencyStop, the watchdog and a
                                 travel limit stop: EPAC_STOP_CAT1 (default)
                                 or EPAC_STOP_CAT0 */
    float pos_min_m;        /**< travel limits [m]: the axis brakes to stay
                                 inside [pos_min, pos_max]; off while
                                 pos_min >= pos_max (default 0, 0) */
    float pos_max_m;        /**< see pos_min_m [m] */
    epac_board_config_t board; /**< the board's encoder and amplifier */
} epac_drive_config_t;

/** The whole configuration of a drive. */
typedef struct {
    epac_config_f32_t comp;    /**< the compensator's config */
    epac_drive_config_t drive; /**< the drive's settings */
} epac_settings_t;

/** |v| above EPAC_OVERSPEED_FACTOR * v_max faults the drive (Overspeed); the
 *  margin lets a loop that tracks a set-point at v_max overshoot a little. */
#define EPAC_OVERSPEED_FACTOR 1.25f

/** Named parameters.  The numeric ids are part of the CAN protocol (the
 *  ParamId signal of firmware/protocol/epac.dbc): append new ones, never
 *  renumber.  1..EPAC_PARAM_COUNT-1 are the compensator's (they re-initialise
 *  it when written), EPAC_PARAM_DRIVE_FIRST.. the drive's. */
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
    EPAC_PARAM_V_MAX = 19,
    EPAC_PARAM_ROB_VEL_AVG = 20,
    EPAC_PARAM_ROB_LO = 21,
    EPAC_PARAM_ROB_G_MASS = 22,
    EPAC_PARAM_ROB_G_SIGMA0 = 23,
    EPAC_PARAM_ROB_G_FC = 24,
    EPAC_PARAM_ROB_G_SIGMA1 = 25,
    EPAC_PARAM_ROB_G_SIGMA2 = 26,
    EPAC_PARAM_ROB_P_MIN = 27,
    EPAC_PARAM_ROB_P_MAX = 28,
    EPAC_PARAM_ROB_V_ON = 29,
    EPAC_PARAM_KI = 30,
    EPAC_PARAM_COUNT,               /**< one past the compensator's ids */
    EPAC_PARAM_DRIVE_FIRST = 32,
    EPAC_PARAM_WATCHDOG_MS = 32,
    EPAC_PARAM_TELEMETRY_HZ = 33,
    EPAC_PARAM_HEARTBEAT_MS = 34,
    EPAC_PARAM_NODE_ID = 35,
    EPAC_PARAM_A_MAX = 36,
    EPAC_PARAM_STOP_CAT = 37,
    EPAC_PARAM_POS_MIN = 38,
    EPAC_PARAM_POS_MAX = 39,
    EPAC_PARAM_ENC_RES = 40,
    EPAC_PARAM_ENC_DIR = 41,
    EPAC_PARAM_AMP_N_PER_V = 42,
    EPAC_PARAM_AMP_OFFSET_V = 43,
    EPAC_PARAM_ENABLE_ACTIVE_HIGH = 44,
    EPAC_PARAM_DRIVE_END,           /**< one past the drive's ids */
    EPAC_PARAM_ID_LIMIT = 256       /**< ids are 8-bit on the bus */
} epac_param_id_t;

/** Flags of a parameter (epac_param_info_t.flags). */
#define EPAC_PF_INTEGER   0x01u /**< whole numbers only */
#define EPAC_PF_MIN_EXCL  0x02u /**< value > min (else value >= min) */
#define EPAC_PF_ZERO_OFF  0x04u /**< 0 is also allowed and means "off" */
#define EPAC_PF_READ_ONLY 0x08u /**< not writable over CAN (the port's choice) */
#define EPAC_PF_DRIVE     0x10u /**< a drive setting, not the compensator's */
#define EPAC_PF_MAX_EXCL  0x20u /**< value < max (else value <= max) */
#define EPAC_PF_SIGN      0x40u /**< exactly -1 or +1 */
#define EPAC_PF_POSITIVE  0x80u /**< must be > 0: a value <= 0 is EPAC_ERR_NOT_POSITIVE */
#define EPAC_PF_BOARD     0x100u /**< a board setting (epac_board_config_t): the
                                      port applies it (epac_hal_board_configure) */

/** Description of one parameter, with its one range. */
typedef struct {
    epac_param_id_t id;     /**< numeric id (CAN) */
    const char *name;       /**< short name used by --set and the tools */
    const char *unit;       /**< SI unit ("kg", "N/m", "-") */
    const char *doc;        /**< one line: what it is, where it comes from */
    float min;              /**< lower end of the range (see EPAC_PF_MIN_EXCL) */
    float max;              /**< upper end of the range, inclusive */
    uint16_t flags;         /**< EPAC_PF_* */
} epac_param_info_t;

/** The constraint a refused value or configuration broke: the Constraint
 *  signal of ParamRefusal and ParamCommitResponse (firmware/protocol/
 *  epac.dbc; the numbers are part of the protocol: append, never renumber).
 *  Each names the bound it sets on the parameter it names (the fault's
 *  param), in that parameter's unit. */
typedef enum {
    EPAC_CONSTRAINT_NONE = 0,
    EPAC_CONSTRAINT_FINITE = 1,          /**< NaN or Inf (bound 0) */
    EPAC_CONSTRAINT_MIN = 2,             /**< value >= bound (> with EPAC_PF_MIN_EXCL;
                                              0 too with EPAC_PF_ZERO_OFF) */
    EPAC_CONSTRAINT_MAX = 3,             /**< value <= bound (< with EPAC_PF_MAX_EXCL) */
    EPAC_CONSTRAINT_INTEGER = 4,         /**< a whole number (bound 0) */
    EPAC_CONSTRAINT_SIGN = 5,            /**< exactly -1 or +1 (bound 1) */
    EPAC_CONSTRAINT_FS_GE_FC = 6,        /**< f_M >= f_m: fs >= bound = fc */
    EPAC_CONSTRAINT_OBSERVER_L1 = 7,     /**< A - Lc Hurwitz: l1 > bound = -(σ1+σ2)/m */
    EPAC_CONSTRAINT_OBSERVER_L2 = 8,     /**< A - Lc Hurwitz: l2 < bound = 1 */
    EPAC_CONSTRAINT_VELOCITY_LOOP = 9,   /**< k dt <= 1: dt <= bound = 1/k */
    EPAC_CONSTRAINT_OBSERVER_STEP = 10,  /**< dt |M(q)|_inf <= 2 (epac_observer.h):
                                              dt <= bound */
    EPAC_CONSTRAINT_ADAPT_LOOP = 11,     /**< N_a = dt γ (σ1/m)^2 φ_max^2 / k < 1
                                              (epac_adapt.h): gamma < bound */
    EPAC_CONSTRAINT_ROBUST_PREDICTOR = 12, /**< rob_lo dt <= 1: rob_lo <= bound = 1/dt */
    EPAC_CONSTRAINT_PI_LOOP = 13,        /**< k_i dt^2 < 4 - 2 k dt (epac_pi.h):
                                              ki < bound */
    EPAC_CONSTRAINT_TELEMETRY_RATE = 14, /**< one sample per period at most:
                                              telemetry_hz <= bound = 1/dt */
    EPAC_CONSTRAINT_BRAKE = 15,          /**< stop_cat 1 (bound 0: it must be 0) or
                                              travel limits (pos_max <= bound =
                                              pos_min: off) need a_max > 0 or
                                              force_max > 0 to brake at */
    EPAC_CONSTRAINT_PORT = 16,           /**< the port refused the board settings or
                                              reports a force limit the drive cannot
                                              use (bound 0) */
    /* an atomic set (docs/protocol.md): why a stage was not there, or not
     * taken (bound: the number of entries where one is given) */
    EPAC_CONSTRAINT_STAGE_NEVER = 17,    /**< no stage was opened since start */
    EPAC_CONSTRAINT_STAGE_CLOSED = 18,   /**< the last stage was closed by a Commit */
    EPAC_CONSTRAINT_STAGE_ABORTED = 19,  /**< the last stage was aborted */
    EPAC_CONSTRAINT_STAGE_EXPIRED = 20,  /**< the last stage was discarded as stale
                                              (EPAC_PARAM_STAGE_TIMEOUT_MS) */
    EPAC_CONSTRAINT_STAGE_LEFT_STATE = 21, /**< the last stage was discarded: the drive
                                              left SwitchOnDisabled */
    EPAC_CONSTRAINT_STAGE_COUNT = 22,    /**< the Commit's Count is not the number of
                                              entries staged (bound: the drive's) */
    EPAC_CONSTRAINT_STAGE_OPEN = 23,     /**< a stage is open (bound: its entries): a
                                              ParamWrite, ParamLoad, Begin or Defaults
                                              waits for its Commit or Abort */
    EPAC_CONSTRAINT_COUNT
} epac_constraint_t;

/** Why a value or a configuration was refused: the parameter named, the
 *  constraint it broke and the bound that constraint sets on it. */
typedef struct {
    epac_param_id_t param;          /**< the parameter named (NONE: none) */
    epac_constraint_t constraint;   /**< which constraint (NONE: none) */
    float bound;                    /**< the bound on param (epac_constraint_t)
                                         [param's unit] */
} epac_param_fault_t;

/** Fill cfg with the paper's Tables 1 and 2 (epac_defaults.h), 1 kHz, the
 *  adaptive mode, a flashed drive's safe limits (force_max 500 N,
 *  v_max 2 m/s; the paper's own runs switch both off, 0) and the robust
 *  mode's default tuning (EPAC_DEFAULT_ROB_* in epac_defaults.h). */
void epac_config_default_f32(epac_config_f32_t *cfg);

/** Defaults: node 1, watchdog 100 ms, heartbeat 100 ms, telemetry 100 Hz,
 *  a_max 20 m/s^2, stop category 1, travel limits off, and the STM32F405
 *  board's encoder (1 um/count, +1) and amplifier (1212.12 N/V, 0 N at
 *  1.65 V, enable active high); epac_defaults.h. */
void epac_drive_config_default(epac_drive_config_t *dcfg);

/** Both of the above. */
void epac_settings_default(epac_settings_t *s);

/** Table entry for id, or NULL when id is not a parameter. */
const epac_param_info_t *epac_param_info(epac_param_id_t id);

/** Id of the parameter called name, or EPAC_PARAM_NONE. */
epac_param_id_t epac_param_find(const char *name);

/** Is value allowed for the parameter on its own (finite, in the table's
 *  range, whole where it must be)?  Couplings are validate's job. */
bool epac_param_in_range(const epac_param_info_t *info, float value);

/** Is value allowed for the parameter on its own?  EPAC_OK, or
 *  EPAC_ERR_NOT_FINITE / EPAC_ERR_NOT_POSITIVE / EPAC_ERR_RANGE with *fault
 *  (may be NULL) naming the parameter, the constraint (FINITE, MIN, MAX,
 *  INTEGER, SIGN) and its bound; on EPAC_OK *fault is all NONE. */
epac_status_t epac_param_check_value(const epac_param_info_t *info, float value,
                                     epac_param_fault_t *fault);

/** Read parameter id of cfg (compensator ids only; mode as 0..5). */
epac_status_t epac_param_get_f32(const epac_config_f32_t *cfg,
                                 epac_param_id_t id, float *value);

/** Write value into compensator parameter id of cfg.  The single value is
 *  checked against its range (EPAC_ERR_NOT_FINITE, EPAC_ERR_RANGE); run
 *  epac_config_validate_f32 on the whole config before using it. */
epac_status_t epac_param_set_f32(epac_config_f32_t *cfg, epac_param_id_t id,
                                 float value);

/** Read any parameter (compensator or drive) of s. */
epac_status_t epac_settings_get(const epac_settings_t *s, epac_param_id_t id,
                                float *value);

/** Read a drive parameter (EPAC_PARAM_DRIVE_FIRST..) of d; EPAC_ERR_UNKNOWN_PARAM
 *  for any other id. */
epac_status_t epac_drive_config_get(const epac_drive_config_t *d, epac_param_id_t id,
                                    float *value);

/** Write any parameter of s, the single value checked against its range;
 *  EPAC_ERR_UNKNOWN_PARAM when id is none.  Validate s before use. */
epac_status_t epac_settings_set(epac_settings_t *s, epac_param_id_t id, float value);

/**
 * Validate a compensator config.  Returns EPAC_OK, or the first problem found
 * with *bad_param naming the field (bad_param may be NULL):
 *  - EPAC_ERR_NOT_FINITE   any field NaN or Inf;
 *  - EPAC_ERR_NOT_POSITIVE a field that must be > 0 (EPAC_PF_POSITIVE) is not;
 *  - EPAC_ERR_RANGE        any other value outside its table range (k_ba in
 *                          (0, 1), ko_sign exactly -1 or +1, mode 0..5, ...);
 *  - EPAC_ERR_ORDER        f_M < f_m (names fs);
 *  - EPAC_ERR_UNSTABLE     a stability bound fails:
 *      * in the modes that run the observer (epac_mode_runs_observer),
 *        A - Lc Hurwitz: trace < 0 and det = σ0 (1 - l2) / m > 0, i.e.
 *        l1 > -(σ1+σ2)/m (names l1) and l2 < 1 (names l2);
 *      * the sampled velocity loop: k dt <= 1 (names dt);
 *      * in the modes that run the observer (epac_mode_runs_observer), the
 *        observer's accuracy limit (epac_observer.h): dt |M(q)|_inf <= 2
 *        at |v| = V_M, α̂ = 1 (names dt), V_M = v_max or, with v_max off,
 *        EPAC_V_UNLIMITED_M_PER_S;
 *      * in the same modes, the sampled adaptation loop (epac_adapt.h):
 *        dt γ (σ1/m)^2 φ_max^2 < k with φ_max = f_M V_M / f_m, the largest
 *        |ẑ v / z_ss(v)| for |v| <= V_M (names gamma);
 *      * the robust mode's explicit velocity predictor (epac_robust.h):
 *        rob_lo dt <= 1 (names rob_lo);
 *      * the sampled PI loop (epac_pi.h): k_i dt^2 < 4 - 2 k dt (names ki).
 * The robust mode's tuning is checked in every mode (a later mode write must
 * not reach an invalid tuning): rob_pmin <= 1 <= rob_pmax and the gains >= 0
 * are table ranges, rob_lo > 0 is "not positive".
 */
epac_status_t epac_config_validate_f32(const epac_config_f32_t *cfg,
                                       epac_param_id_t *bad_param);

/** epac_config_validate_f32 with the whole reason: *fault (may be NULL)
 *  gets the parameter named, the constraint and the bound it sets on that
 *  parameter (epac_constraint_t): e.g. N_a >= 1 names gamma with the γ at
 *  which N_a = 1 as the bound.  All NONE on EPAC_OK. */
epac_status_t epac_config_check_f32(const epac_config_f32_t *cfg, epac_param_fault_t *fault);

/** Validate drive settings against the period dt_s: every value in its
 *  range, telemetry at most one sample per control period.  EPAC_OK or
 *  EPAC_ERR_RANGE / EPAC_ERR_NOT_FINITE / EPAC_ERR_NOT_POSITIVE with
 *  *bad_param naming it. */
epac_status_t epac_drive_config_validate(const epac_drive_config_t *dcfg, float dt_s,
                                         epac_param_id_t *bad_param);

/** epac_drive_config_validate with the whole reason (as epac_config_check_f32). */
epac_status_t epac_drive_config_check(const epac_drive_config_t *dcfg, float dt_s,
                                      epac_param_fault_t *fault);

/** Both validations, compensator first, then the couplings between them:
 *  stop_cat 1 and travel limits need a deceleration to brake at (a_max > 0
 *  or force_max > 0; EPAC_ERR_RANGE naming stop_cat or pos_max). */
epac_status_t epac_settings_validate(const epac_settings_t *s, epac_param_id_t *bad_param);

/** epac_settings_validate with the whole reason (as epac_config_check_f32;
 *  the couplings are EPAC_CONSTRAINT_BRAKE). */
epac_status_t epac_settings_check(const epac_settings_t *s, epac_param_fault_t *fault);

/** The speed V_M the bounds assume: v_max, or EPAC_V_UNLIMITED_M_PER_S when
 *  the limit is off. */
float epac_config_speed_bound(const epac_config_f32_t *cfg);

/** The adaptation loop number N_a = dt γ (σ1/m)^2 φ_max^2 / k of a config
 *  (validation needs N_a < 1; see epac_config_validate_f32). */
float epac_config_adapt_loop_number(const epac_config_f32_t *cfg);

/** The observer's dt |M(q_max)|_inf (validation needs <= 2). */
float epac_config_observer_step_number(const epac_config_f32_t *cfg);

#endif /* EPAC_PARAMS_H */
