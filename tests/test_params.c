/*
 * test_params.c - the runtime configuration (firmware/src/epac_params_f32.c):
 * the defaults against the paper's Tables 1 and 2, every documented rejection
 * path of epac_config_validate_f32 (status AND the field it names), the
 * named-parameter table, get/set, and the status strings.
 */
#include "unity.h"
#include "expect_assert.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "epac/epac_params.h"
#include "epac/epac_status.h"

/* Tolerances, named by what they cover. */
#define TOL_TABLE     1e-6f   /* a default vs its table value (O(1..200)) */
#define TOL_SMALL     1e-9f   /* small defaults: v_s = 1e-3, dt = 1e-3 */
#define TOL_ROUNDTRIP 0.0f    /* set then get must return the very same float */

void setUp(void);
void tearDown(void);
void test_defaults_are_tables_1_and_2(void);
void test_defaults_validate_ok(void);
void test_bad_param_may_be_null(void);
void test_non_positive_fields_rejected(void);
void test_non_finite_fields_rejected(void);
void test_non_finite_wins_over_later_checks(void);
void test_fs_order(void);
void test_kba_range(void);
void test_ko_sign_range(void);
void test_force_max_range(void);
void test_robust_tuning_ranges(void);
void test_mode_range_in_struct(void);
void test_observer_gain_unstable(void);
void test_rate_too_slow_for_k(void);
void test_param_table_names_unique_and_findable(void);
void test_param_info_out_of_range(void);
void test_param_get_set_roundtrip(void);
void test_param_set_non_finite_refused(void);
void test_param_mode_set(void);
void test_param_unknown_id_refused(void);
void test_status_strings_distinct(void);
void test_adaptation_loop_bound(void);
void test_observer_step_bound(void);
void test_v_max_range_and_bounds(void);
void test_param_set_checks_the_range(void);
void test_programmer_bugs_assert(void);
void test_mode_outside_the_enum_is_named_first(void);
void test_dt_outside_its_range_is_a_range_error(void);
void test_l1_at_the_hurwitz_bound_is_unstable(void);
void test_observer_step_number_by_hand(void);
void test_set_mode_touches_only_the_mode(void);

static epac_config_f32_t cfg;
static epac_config_f32_t base;   /* what run_bad_cases starts each case from */

void setUp(void)
{
    epac_config_default_f32(&cfg);
    base = cfg;
}

void tearDown(void)
{
}

/* ---- defaults ------------------------------------------------------------- */

void test_defaults_are_tables_1_and_2(void)
{
    /* Table 1 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_TABLE, 10.0f, cfg.model.mass_kg);
    TEST_ASSERT_FLOAT_WITHIN(TOL_TABLE, 100.0f, cfg.model.sigma0_n_per_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_TABLE, 10.0f, cfg.model.sigma1_ns_per_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_TABLE, 0.4f, cfg.model.sigma2_ns_per_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_TABLE, 50.0f, cfg.model.fc_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_TABLE, 200.0f, cfg.model.fs_n);
    /* eq. (23) exp(-(1000 v)^2) -> v_s = 1e-3; eq. (24) -> k_ba = 0.7169 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_SMALL, 1.0e-3f, cfg.model.vs_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_TABLE, 0.7169f, cfg.model.k_ba);
    /* Table 2 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_TABLE, 13.96f, cfg.gains.l1_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_TABLE, 0.6667f, cfg.gains.l2);
    TEST_ASSERT_FLOAT_WITHIN(TOL_TABLE, 100.0f, cfg.gains.k_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_TABLE, 10.0f, cfg.gains.ko);
    TEST_ASSERT_FLOAT_WITHIN(TOL_TABLE, 0.1f, cfg.gains.gamma);
    /* project choices (docs/model.md): alpha_hat0 = 0, 1 kHz, adaptive; and a
     * flashed drive's safe limits: 500 N, 2 m/s (the paper's runs set 0, 0) */
    TEST_ASSERT_FLOAT_WITHIN(TOL_TABLE, 0.0f, cfg.gains.alpha_hat0);
    TEST_ASSERT_FLOAT_WITHIN(TOL_SMALL, 1.0e-3f, cfg.dt_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_TABLE, 500.0f, cfg.force_max_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_TABLE, 2.0f, cfg.v_max_m_per_s);
    TEST_ASSERT_EQUAL_INT(EPAC_MODE_ADAPTIVE, cfg.mode);
}

void test_defaults_validate_ok(void)
{
    epac_param_id_t bad = EPAC_PARAM_COUNT;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_config_validate_f32(&cfg, &bad));
}

void test_bad_param_may_be_null(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_config_validate_f32(&cfg, NULL));
    cfg.model.mass_kg = 0.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_POSITIVE, epac_config_validate_f32(&cfg, NULL));
}

/* ---- validation: one bad field at a time ---------------------------------- */

/* Write value into field id of a fresh default config (directly into the
 * struct, not through epac_param_set_f32, which refuses non-finite values),
 * validate, and check the status and the named field. */
typedef struct {
    epac_param_id_t id;
    float value;
    epac_status_t status;
    epac_param_id_t named;
} bad_case_t;

static float *field_of(epac_config_f32_t *c, epac_param_id_t id)
{
    switch (id) {
    case EPAC_PARAM_MASS:       return &c->model.mass_kg;
    case EPAC_PARAM_SIGMA0:     return &c->model.sigma0_n_per_m;
    case EPAC_PARAM_SIGMA1:     return &c->model.sigma1_ns_per_m;
    case EPAC_PARAM_SIGMA2:     return &c->model.sigma2_ns_per_m;
    case EPAC_PARAM_FC:         return &c->model.fc_n;
    case EPAC_PARAM_FS:         return &c->model.fs_n;
    case EPAC_PARAM_VS:         return &c->model.vs_m_per_s;
    case EPAC_PARAM_KBA:        return &c->model.k_ba;
    case EPAC_PARAM_L1:         return &c->gains.l1_per_s;
    case EPAC_PARAM_L2:         return &c->gains.l2;
    case EPAC_PARAM_K:          return &c->gains.k_per_s;
    case EPAC_PARAM_KO:         return &c->gains.ko;
    case EPAC_PARAM_GAMMA:      return &c->gains.gamma;
    case EPAC_PARAM_ALPHA_HAT0: return &c->gains.alpha_hat0;
    case EPAC_PARAM_DT:         return &c->dt_s;
    case EPAC_PARAM_FORCE_MAX:  return &c->force_max_n;
    case EPAC_PARAM_KO_SIGN:    return &c->gains.ko_sign;
    case EPAC_PARAM_V_MAX:      return &c->v_max_m_per_s;
    case EPAC_PARAM_ROB_VEL_AVG: return &c->robust.vel_avg;
    case EPAC_PARAM_ROB_LO:     return &c->robust.lo_per_s;
    case EPAC_PARAM_ROB_G_MASS: return &c->robust.g_mass;
    case EPAC_PARAM_ROB_G_SIGMA0: return &c->robust.g_sigma0;
    case EPAC_PARAM_ROB_G_FC:   return &c->robust.g_fc;
    case EPAC_PARAM_ROB_G_SIGMA1: return &c->robust.g_sigma1;
    case EPAC_PARAM_ROB_G_SIGMA2: return &c->robust.g_sigma2;
    case EPAC_PARAM_ROB_P_MIN:  return &c->robust.p_min;
    case EPAC_PARAM_ROB_P_MAX:  return &c->robust.p_max;
    case EPAC_PARAM_ROB_V_ON:   return &c->robust.v_on_m_per_s;
    case EPAC_PARAM_KI:         return &c->gains.ki_per_s2;
    default:                    return NULL;
    }
}

static void run_bad_cases(const bad_case_t *cases, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        cfg = base;
        float *f = field_of(&cfg, cases[i].id);
        TEST_ASSERT_NOT_NULL(f);
        *f = cases[i].value;
        epac_param_id_t bad = EPAC_PARAM_NONE;
        const epac_status_t st = epac_config_validate_f32(&cfg, &bad);
        const epac_param_info_t *info = epac_param_info(cases[i].named);
        TEST_ASSERT_NOT_NULL(info);
        TEST_ASSERT_EQUAL_INT_MESSAGE(cases[i].status, st, info->name);
        TEST_ASSERT_EQUAL_INT_MESSAGE(cases[i].named, bad, info->name);
    }
}

void test_non_positive_fields_rejected(void)
{
    /* eq. (2) needs σ0, σ1, σ2 > 0; m, f_m, v_s > 0; k, k_o, γ, dt > 0.
     * Both 0 and a negative value for each. */
    static const bad_case_t cases[] = {
        {EPAC_PARAM_MASS, 0.0f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_MASS},
        {EPAC_PARAM_MASS, -10.0f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_MASS},
        {EPAC_PARAM_SIGMA0, 0.0f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_SIGMA0},
        {EPAC_PARAM_SIGMA0, -1.0f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_SIGMA0},
        {EPAC_PARAM_SIGMA1, 0.0f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_SIGMA1},
        {EPAC_PARAM_SIGMA1, -1.0f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_SIGMA1},
        {EPAC_PARAM_SIGMA2, 0.0f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_SIGMA2},
        {EPAC_PARAM_SIGMA2, -0.4f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_SIGMA2},
        {EPAC_PARAM_FC, 0.0f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_FC},
        {EPAC_PARAM_FC, -50.0f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_FC},
        {EPAC_PARAM_VS, 0.0f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_VS},
        {EPAC_PARAM_VS, -1.0e-3f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_VS},
        {EPAC_PARAM_K, 0.0f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_K},
        {EPAC_PARAM_K, -100.0f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_K},
        {EPAC_PARAM_KO, 0.0f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_KO},
        {EPAC_PARAM_KO, -10.0f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_KO},
        {EPAC_PARAM_GAMMA, 0.0f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_GAMMA},
        {EPAC_PARAM_GAMMA, -0.1f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_GAMMA},
        {EPAC_PARAM_DT, 0.0f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_DT},
        {EPAC_PARAM_DT, -1.0e-3f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_DT},
    };
    run_bad_cases(cases, sizeof(cases) / sizeof(cases[0]));
}

void test_non_finite_fields_rejected(void)
{
    static const bad_case_t cases[] = {
        {EPAC_PARAM_MASS, NAN, EPAC_ERR_NOT_FINITE, EPAC_PARAM_MASS},
        {EPAC_PARAM_SIGMA0, INFINITY, EPAC_ERR_NOT_FINITE, EPAC_PARAM_SIGMA0},
        {EPAC_PARAM_FS, -INFINITY, EPAC_ERR_NOT_FINITE, EPAC_PARAM_FS},
        {EPAC_PARAM_KBA, NAN, EPAC_ERR_NOT_FINITE, EPAC_PARAM_KBA},
        {EPAC_PARAM_L1, NAN, EPAC_ERR_NOT_FINITE, EPAC_PARAM_L1},
        {EPAC_PARAM_L1, INFINITY, EPAC_ERR_NOT_FINITE, EPAC_PARAM_L1},
        {EPAC_PARAM_L2, -INFINITY, EPAC_ERR_NOT_FINITE, EPAC_PARAM_L2},
        {EPAC_PARAM_ALPHA_HAT0, NAN, EPAC_ERR_NOT_FINITE, EPAC_PARAM_ALPHA_HAT0},
        {EPAC_PARAM_ALPHA_HAT0, INFINITY, EPAC_ERR_NOT_FINITE, EPAC_PARAM_ALPHA_HAT0},
        {EPAC_PARAM_DT, NAN, EPAC_ERR_NOT_FINITE, EPAC_PARAM_DT},
        {EPAC_PARAM_FORCE_MAX, INFINITY, EPAC_ERR_NOT_FINITE, EPAC_PARAM_FORCE_MAX},
    };
    run_bad_cases(cases, sizeof(cases) / sizeof(cases[0]));
}

void test_non_finite_wins_over_later_checks(void)
{
    /* finiteness is checked first ("comparisons with NaN lie"): a NaN in a
     * later field is reported even though m = 0 is also bad */
    cfg.model.mass_kg = 0.0f;
    cfg.gains.gamma = NAN;
    epac_param_id_t bad = EPAC_PARAM_NONE;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_FINITE, epac_config_validate_f32(&cfg, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_GAMMA, bad);
}

void test_fs_order(void)
{
    static const bad_case_t cases[] = {
        /* f_M < f_m = 50 -> ORDER naming fs */
        {EPAC_PARAM_FS, 49.0f, EPAC_ERR_ORDER, EPAC_PARAM_FS},
        {EPAC_PARAM_FS, 0.0f, EPAC_ERR_ORDER, EPAC_PARAM_FS},
    };
    run_bad_cases(cases, sizeof(cases) / sizeof(cases[0]));
    /* f_M == f_m (no Stribeck peak) is allowed */
    epac_config_default_f32(&cfg);
    cfg.model.fs_n = cfg.model.fc_n;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_config_validate_f32(&cfg, NULL));
}

/* ko_sign: exactly +1 (the default) or -1 (eq. (14) as printed). */
void test_ko_sign_range(void)
{
    static const bad_case_t cases[] = {
        {EPAC_PARAM_KO_SIGN, 0.0f, EPAC_ERR_RANGE, EPAC_PARAM_KO_SIGN},
        {EPAC_PARAM_KO_SIGN, 0.5f, EPAC_ERR_RANGE, EPAC_PARAM_KO_SIGN},
        {EPAC_PARAM_KO_SIGN, -2.0f, EPAC_ERR_RANGE, EPAC_PARAM_KO_SIGN},
        {EPAC_PARAM_KO_SIGN, NAN, EPAC_ERR_NOT_FINITE, EPAC_PARAM_KO_SIGN},
    };
    run_bad_cases(cases, sizeof(cases) / sizeof(cases[0]));
    epac_config_default_f32(&cfg);
    TEST_ASSERT_FLOAT_WITHIN(TOL_ROUNDTRIP, 1.0f, cfg.gains.ko_sign);
    cfg.gains.ko_sign = -1.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_config_validate_f32(&cfg, NULL));
}

void test_kba_range(void)
{
    /* k_ba must lie in the open interval (0, 1) */
    static const bad_case_t cases[] = {
        {EPAC_PARAM_KBA, 0.0f, EPAC_ERR_RANGE, EPAC_PARAM_KBA},
        {EPAC_PARAM_KBA, 1.0f, EPAC_ERR_RANGE, EPAC_PARAM_KBA},
        {EPAC_PARAM_KBA, -0.5f, EPAC_ERR_RANGE, EPAC_PARAM_KBA},
        {EPAC_PARAM_KBA, 1.5f, EPAC_ERR_RANGE, EPAC_PARAM_KBA},
    };
    run_bad_cases(cases, sizeof(cases) / sizeof(cases[0]));
    epac_config_default_f32(&cfg);
    cfg.model.k_ba = 0.999f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_config_validate_f32(&cfg, NULL));
}

void test_force_max_range(void)
{
    static const bad_case_t cases[] = {
        {EPAC_PARAM_FORCE_MAX, -1.0f, EPAC_ERR_RANGE, EPAC_PARAM_FORCE_MAX},
    };
    run_bad_cases(cases, sizeof(cases) / sizeof(cases[0]));
    /* 0 = no limit, and a positive limit, are fine */
    epac_config_default_f32(&cfg);
    cfg.force_max_n = 500.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_config_validate_f32(&cfg, NULL));
}

/* The robust mode's tuning (validated in every mode): rob_vel_avg exactly
 * 0, 1 or 2 (auto), gains and v_on >= 0 (0 = that estimate fixed), the box
 * 0 < p_min <= 1 <= p_max, rob_lo > 0 with rob_lo dt <= 1. */
void test_robust_tuning_ranges(void)
{
    static const bad_case_t cases[] = {
        {EPAC_PARAM_ROB_VEL_AVG, 0.5f, EPAC_ERR_RANGE, EPAC_PARAM_ROB_VEL_AVG},
        {EPAC_PARAM_ROB_VEL_AVG, -1.0f, EPAC_ERR_RANGE, EPAC_PARAM_ROB_VEL_AVG},
        {EPAC_PARAM_ROB_VEL_AVG, 1.5f, EPAC_ERR_RANGE, EPAC_PARAM_ROB_VEL_AVG},
        {EPAC_PARAM_ROB_VEL_AVG, 3.0f, EPAC_ERR_RANGE, EPAC_PARAM_ROB_VEL_AVG},
        {EPAC_PARAM_ROB_LO, 0.0f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_ROB_LO},
        {EPAC_PARAM_ROB_LO, -5.0f, EPAC_ERR_NOT_POSITIVE, EPAC_PARAM_ROB_LO},
        {EPAC_PARAM_ROB_LO, 1001.0f, EPAC_ERR_UNSTABLE, EPAC_PARAM_ROB_LO},
        {EPAC_PARAM_ROB_G_MASS, -0.01f, EPAC_ERR_RANGE, EPAC_PARAM_ROB_G_MASS},
        {EPAC_PARAM_ROB_G_SIGMA0, -1.0f, EPAC_ERR_RANGE, EPAC_PARAM_ROB_G_SIGMA0},
        {EPAC_PARAM_ROB_G_FC, -1.0f, EPAC_ERR_RANGE, EPAC_PARAM_ROB_G_FC},
        {EPAC_PARAM_ROB_G_SIGMA1, -1.0f, EPAC_ERR_RANGE, EPAC_PARAM_ROB_G_SIGMA1},
        {EPAC_PARAM_ROB_G_SIGMA2, -1.0f, EPAC_ERR_RANGE, EPAC_PARAM_ROB_G_SIGMA2},
        {EPAC_PARAM_ROB_P_MIN, 0.0f, EPAC_ERR_RANGE, EPAC_PARAM_ROB_P_MIN},
        {EPAC_PARAM_ROB_P_MIN, 1.01f, EPAC_ERR_RANGE, EPAC_PARAM_ROB_P_MIN},
        {EPAC_PARAM_ROB_P_MAX, 0.99f, EPAC_ERR_RANGE, EPAC_PARAM_ROB_P_MAX},
        {EPAC_PARAM_ROB_V_ON, -0.001f, EPAC_ERR_RANGE, EPAC_PARAM_ROB_V_ON},
        {EPAC_PARAM_ROB_V_ON, NAN, EPAC_ERR_NOT_FINITE, EPAC_PARAM_ROB_V_ON},
    };
    run_bad_cases(cases, sizeof(cases) / sizeof(cases[0]));
    /* the edges are accepted: l_o dt = 1 exactly (dt = 1/128), gains 0, a
     * degenerate box [1, 1] (no adaptation at all), v_on = 0 */
    epac_config_default_f32(&cfg);
    cfg.dt_s = 0.0078125f;
    cfg.gains.k_per_s = 128.0f;
    cfg.robust.lo_per_s = 128.0f;
    cfg.robust.g_mass = 0.0f;
    cfg.robust.p_min = 1.0f;
    cfg.robust.p_max = 1.0f;
    cfg.robust.v_on_m_per_s = 0.0f;
    cfg.robust.vel_avg = 1.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_config_validate_f32(&cfg, NULL));
}

void test_mode_range_in_struct(void)
{
    epac_param_id_t bad = EPAC_PARAM_NONE;
    cfg.mode = EPAC_MODE_COUNT;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_config_validate_f32(&cfg, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_MODE, bad);
    cfg.mode = (epac_mode_t)-1;
    bad = EPAC_PARAM_NONE;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_config_validate_f32(&cfg, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_MODE, bad);
    cfg.mode = EPAC_MODE_NONE;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_config_validate_f32(&cfg, NULL));
}

void test_observer_gain_unstable(void)
{
    /* A - Lc Hurwitz <=> l1 > -(σ1+σ2)/m = -10.4/10 = -1.04 and l2 < 1 */
    static const bad_case_t cases[] = {
        {EPAC_PARAM_L2, 1.0f, EPAC_ERR_UNSTABLE, EPAC_PARAM_L2},
        {EPAC_PARAM_L2, 1.5f, EPAC_ERR_UNSTABLE, EPAC_PARAM_L2},
        {EPAC_PARAM_L1, -2.0f, EPAC_ERR_UNSTABLE, EPAC_PARAM_L1},
        {EPAC_PARAM_L1, -1.05f, EPAC_ERR_UNSTABLE, EPAC_PARAM_L1},  /* trace +0.01 */
    };
    run_bad_cases(cases, sizeof(cases) / sizeof(cases[0]));
    /* just inside both bounds: trace of A - Lc = -(σ1+σ2)/m - l1
     * = -1.04 + 1.0 = -0.04 < 0 and det = σ0 (1 - l2)/m = 0.1 > 0 */
    epac_config_default_f32(&cfg);
    cfg.gains.l1_per_s = -1.0f;
    cfg.gains.l2 = 0.99f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_config_validate_f32(&cfg, NULL));
}

void test_rate_too_slow_for_k(void)
{
    /* k dt <= 1 required.  dt = 1/128 s is exact in float: k = 128 gives
     * k dt = 1 exactly (accepted), k = 129 gives 1.0078 (UNSTABLE, dt). */
    cfg.dt_s = 0.0078125f;
    cfg.gains.k_per_s = 128.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_config_validate_f32(&cfg, NULL));
    cfg.gains.k_per_s = 129.0f;
    epac_param_id_t bad = EPAC_PARAM_NONE;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_UNSTABLE, epac_config_validate_f32(&cfg, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_DT, bad);
    /* default k = 100 with dt = 20 ms: k dt = 2 */
    epac_config_default_f32(&cfg);
    cfg.dt_s = 0.02f;
    bad = EPAC_PARAM_NONE;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_UNSTABLE, epac_config_validate_f32(&cfg, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_DT, bad);
}

/* ---- parameter table ------------------------------------------------------ */

void test_param_table_names_unique_and_findable(void)
{
    for (int i = (int)EPAC_PARAM_NONE + 1; i < (int)EPAC_PARAM_COUNT; i++) {
        const epac_param_info_t *info = epac_param_info((epac_param_id_t)i);
        TEST_ASSERT_NOT_NULL(info);
        TEST_ASSERT_EQUAL_INT(i, info->id);
        TEST_ASSERT_NOT_NULL(info->name);
        TEST_ASSERT_NOT_NULL(info->unit);
        TEST_ASSERT_NOT_NULL(info->doc);
        TEST_ASSERT_TRUE(info->name[0] != '\0');
        TEST_ASSERT_TRUE(info->unit[0] != '\0');
        TEST_ASSERT_TRUE(info->doc[0] != '\0');
        /* find(name) round-trips */
        TEST_ASSERT_EQUAL_INT_MESSAGE(i, epac_param_find(info->name), info->name);
        for (int j = i + 1; j < (int)EPAC_PARAM_COUNT; j++) {
            const epac_param_info_t *other = epac_param_info((epac_param_id_t)j);
            TEST_ASSERT_NOT_NULL(other);
            TEST_ASSERT_FALSE_MESSAGE(strcmp(info->name, other->name) == 0, info->name);
        }
    }
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_NONE, epac_param_find("nope"));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_NONE, epac_param_find(""));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_NONE, epac_param_find(NULL));
    /* a few names the front ends rely on */
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_MASS, epac_param_find("m"));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_SIGMA0, epac_param_find("sigma0"));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_MODE, epac_param_find("mode"));
}

void test_param_info_out_of_range(void)
{
    TEST_ASSERT_NULL(epac_param_info(EPAC_PARAM_NONE));
    TEST_ASSERT_NULL(epac_param_info(EPAC_PARAM_COUNT));
    TEST_ASSERT_NULL(epac_param_info((epac_param_id_t)-1));
    TEST_ASSERT_NULL(epac_param_info((epac_param_id_t)200));
}

void test_param_get_set_roundtrip(void)
{
    for (int i = (int)EPAC_PARAM_NONE + 1; i < (int)EPAC_PARAM_COUNT; i++) {
        const epac_param_id_t id = (epac_param_id_t)i;
        if (id == EPAC_PARAM_MODE) {
            continue;   /* test_param_mode_set */
        }
        epac_config_default_f32(&cfg);
        /* distinct per id, inside the parameter's range */
        const epac_param_info_t *info = epac_param_info(id);
        float value = 1.25f + 0.5f * (float)i;
        if ((info->flags & EPAC_PF_SIGN) != 0u) {
            value = -1.0f;
        } else if (!epac_param_in_range(info, value)) {
            /* a whole-number range (rob_vel_avg): its top */
            value = ((info->flags & EPAC_PF_INTEGER) != 0u) ? info->max
                                                             : 0.5f * (info->min + info->max);
        }
        TEST_ASSERT_TRUE(epac_param_in_range(info, value));
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_set_f32(&cfg, id, value));
        /* lands in the right struct field ... */
        const float *f = field_of(&cfg, id);
        TEST_ASSERT_NOT_NULL(f);
        TEST_ASSERT_FLOAT_WITHIN_MESSAGE(TOL_ROUNDTRIP, value, *f,
                                         epac_param_info(id)->name);
        /* ... and only there: every other field still has its default */
        epac_config_f32_t ref;
        epac_config_default_f32(&ref);
        *field_of(&ref, id) = value;
        TEST_ASSERT_TRUE_MESSAGE(memcmp(&ref, &cfg, sizeof(cfg)) == 0,
                                 epac_param_info(id)->name);
        /* ... and get reads it back */
        float got = -1.0f;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_get_f32(&cfg, id, &got));
        TEST_ASSERT_FLOAT_WITHIN_MESSAGE(TOL_ROUNDTRIP, value, got,
                                         epac_param_info(id)->name);
    }
    /* get of the defaults gives the table values */
    epac_config_default_f32(&cfg);
    float got = 0.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_get_f32(&cfg, EPAC_PARAM_MASS, &got));
    TEST_ASSERT_FLOAT_WITHIN(TOL_TABLE, 10.0f, got);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_get_f32(&cfg, EPAC_PARAM_L2, &got));
    TEST_ASSERT_FLOAT_WITHIN(TOL_TABLE, 0.6667f, got);
}

void test_param_set_non_finite_refused(void)
{
    for (int i = (int)EPAC_PARAM_NONE + 1; i < (int)EPAC_PARAM_COUNT; i++) {
        const epac_param_id_t id = (epac_param_id_t)i;
        epac_config_default_f32(&cfg);
        const epac_config_f32_t before = cfg;
        TEST_ASSERT_EQUAL_INT_MESSAGE(EPAC_ERR_NOT_FINITE,
                                      epac_param_set_f32(&cfg, id, NAN),
                                      epac_param_info(id)->name);
        TEST_ASSERT_EQUAL_INT_MESSAGE(EPAC_ERR_NOT_FINITE,
                                      epac_param_set_f32(&cfg, id, INFINITY),
                                      epac_param_info(id)->name);
        TEST_ASSERT_EQUAL_INT_MESSAGE(EPAC_ERR_NOT_FINITE,
                                      epac_param_set_f32(&cfg, id, -INFINITY),
                                      epac_param_info(id)->name);
        /* the config is left untouched */
        TEST_ASSERT_TRUE_MESSAGE(memcmp(&before, &cfg, sizeof(cfg)) == 0,
                                 epac_param_info(id)->name);
    }
}

void test_param_mode_set(void)
{
    static const epac_mode_t modes[] = {EPAC_MODE_ADAPTIVE, EPAC_MODE_VISCOUS,
                                        EPAC_MODE_NONE, EPAC_MODE_ROBUST, EPAC_MODE_PI,
                                        EPAC_MODE_FORCE};
    for (size_t i = 0; i < sizeof(modes) / sizeof(modes[0]); i++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK,
                              epac_param_set_f32(&cfg, EPAC_PARAM_MODE, (float)i));
        TEST_ASSERT_EQUAL_INT(modes[i], cfg.mode);
        float got = -1.0f;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_get_f32(&cfg, EPAC_PARAM_MODE, &got));
        TEST_ASSERT_FLOAT_WITHIN(TOL_ROUNDTRIP, (float)i, got);
    }
    /* 6 (= COUNT), -1 and a non-integer are out of range; mode unchanged */
    cfg.mode = EPAC_MODE_VISCOUS;
    static const float refused[] = {6.0f, -1.0f, 0.5f, 1.0001f, 100.0f};
    for (size_t i = 0; i < sizeof(refused) / sizeof(refused[0]); i++) {
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE,
                              epac_param_set_f32(&cfg, EPAC_PARAM_MODE, refused[i]));
        TEST_ASSERT_EQUAL_INT(EPAC_MODE_VISCOUS, cfg.mode);
    }
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_FINITE,
                          epac_param_set_f32(&cfg, EPAC_PARAM_MODE, NAN));
    TEST_ASSERT_EQUAL_INT(EPAC_MODE_VISCOUS, cfg.mode);
}

void test_param_unknown_id_refused(void)
{
    static const int ids[] = {(int)EPAC_PARAM_NONE, (int)EPAC_PARAM_COUNT, -1, 99};
    for (size_t i = 0; i < sizeof(ids) / sizeof(ids[0]); i++) {
        const epac_param_id_t id = (epac_param_id_t)ids[i];
        const epac_config_f32_t before = cfg;
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_UNKNOWN_PARAM, epac_param_set_f32(&cfg, id, 1.0f));
        TEST_ASSERT_TRUE(memcmp(&before, &cfg, sizeof(cfg)) == 0);
        float got = 12.5f;
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_UNKNOWN_PARAM, epac_param_get_f32(&cfg, id, &got));
        TEST_ASSERT_FLOAT_WITHIN(TOL_ROUNDTRIP, 12.5f, got);   /* not written */
    }
}

/* ---- status strings ------------------------------------------------------- */

void test_status_strings_distinct(void)
{
    TEST_ASSERT_EQUAL_STRING("ok", epac_status_str(EPAC_OK));
    TEST_ASSERT_EQUAL_STRING("not-finite", epac_status_str(EPAC_ERR_NOT_FINITE));
    for (int i = 0; i < (int)EPAC_STATUS_COUNT; i++) {
        const char *s = epac_status_str((epac_status_t)i);
        TEST_ASSERT_NOT_NULL(s);
        TEST_ASSERT_TRUE(s[0] != '\0');
        for (int j = i + 1; j < (int)EPAC_STATUS_COUNT; j++) {
            const char *t = epac_status_str((epac_status_t)j);
            TEST_ASSERT_NOT_NULL(t);
            TEST_ASSERT_FALSE_MESSAGE(strcmp(s, t) == 0, s);
        }
    }
    /* an out-of-range value still gives a usable string, and says so */
    TEST_ASSERT_EQUAL_STRING("unknown-status", epac_status_str(EPAC_STATUS_COUNT));
    TEST_ASSERT_EQUAL_STRING("unknown-status", epac_status_str((epac_status_t)77));
}

/* The sampled adaptation loop.  With c = (σ1/m) f_M v_max / f_m
 * the (ṽ, α̃) loop of epac_adapt.h is stable while dt γ c^2 < k.  The paper:
 * c = 1 * 200 * 80 / 50 = 320 m/s^2, N_a = 1e-3 * 0.1 * 320^2 / 100 = 0.1024. */
void test_adaptation_loop_bound(void)
{
    cfg.v_max_m_per_s = 0.0f;   /* off: the bounds assume 80 m/s */
    base = cfg;
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 80.0f, epac_config_speed_bound(&cfg));
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 0.1024f, epac_config_adapt_loop_number(&cfg));
    static const bad_case_t cases[] = {
        {EPAC_PARAM_GAMMA, 1.0e6f, EPAC_ERR_UNSTABLE, EPAC_PARAM_GAMMA},    /* ran to RMS 33 m/s */
        /* these two fail the observer's bound first (σ1/m = 1e3, 1e4 1/s) */
        {EPAC_PARAM_SIGMA1, 1.0e4f, EPAC_ERR_UNSTABLE, EPAC_PARAM_DT},      /* RMS 2161 m/s */
        {EPAC_PARAM_MASS, 1.0e-3f, EPAC_ERR_UNSTABLE, EPAC_PARAM_DT},       /* RMS 8.9e14 m/s */
        {EPAC_PARAM_GAMMA, 0.98f, EPAC_ERR_UNSTABLE, EPAC_PARAM_GAMMA},     /* N_a = 1.0035 */
    };
    run_bad_cases(cases, sizeof(cases) / sizeof(cases[0]));
    cfg = base;
    cfg.gains.gamma = 0.97f;   /* N_a = 0.9933: just inside */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_config_validate_f32(&cfg, NULL));
}

/* The observer's accuracy limit dt |M(q_max)|_inf <= 2 (epac_observer.h).
 * Paper, v_max 80: q = 100 * 80 / 50 = 160, row 1 = |-1.04 - 13.96 - 10| +
 * |-10 + 160| = 175, row 2 = |1 - 0.6667 + 10| + 160 = 170.33 -> 0.175. */
void test_observer_step_bound(void)
{
    cfg.v_max_m_per_s = 80.0f;
    base = cfg;
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 0.175f, epac_config_observer_step_number(&cfg));
    static const bad_case_t cases[] = {
        {EPAC_PARAM_SIGMA0, 1.0e38f, EPAC_ERR_RANGE, EPAC_PARAM_SIGMA0},  /* wrote NaN rows */
        {EPAC_PARAM_SIGMA0, 1.3e3f, EPAC_ERR_UNSTABLE, EPAC_PARAM_DT},    /* row 2: 2090 -> 2.09 */
        {EPAC_PARAM_L1, 2.0e3f, EPAC_ERR_UNSTABLE, EPAC_PARAM_DT},
    };
    run_bad_cases(cases, sizeof(cases) / sizeof(cases[0]));
    cfg = base;
    cfg.model.sigma0_n_per_m = 1.1e3f;   /* q = 1760, row 2 = 1770.3 -> 1.77 */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_config_validate_f32(&cfg, NULL));
}

/* v_max: 0 (off) or [1e-3, 1000] m/s; both bounds above scale with it. */
void test_v_max_range_and_bounds(void)
{
    static const bad_case_t cases[] = {
        {EPAC_PARAM_V_MAX, -1.0f, EPAC_ERR_RANGE, EPAC_PARAM_V_MAX},
        {EPAC_PARAM_V_MAX, 1.0e-4f, EPAC_ERR_RANGE, EPAC_PARAM_V_MAX},
        {EPAC_PARAM_V_MAX, 1001.0f, EPAC_ERR_RANGE, EPAC_PARAM_V_MAX},
        {EPAC_PARAM_V_MAX, 1000.0f, EPAC_ERR_UNSTABLE, EPAC_PARAM_DT},   /* observer: 2.015 */
        {EPAC_PARAM_V_MAX, 300.0f, EPAC_ERR_UNSTABLE, EPAC_PARAM_GAMMA},  /* N_a = 1.44 */
    };
    run_bad_cases(cases, sizeof(cases) / sizeof(cases[0]));
    cfg.v_max_m_per_s = 20.0f;
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 0.0064f, epac_config_adapt_loop_number(&cfg));
    cfg.v_max_m_per_s = 0.0f;   /* off is valid: the bounds assume 80 m/s */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_config_validate_f32(&cfg, NULL));
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 0.1024f, epac_config_adapt_loop_number(&cfg));
}

/* The single-value check of set uses the table's range. */
void test_param_set_checks_the_range(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_param_set_f32(&cfg, EPAC_PARAM_KBA, 1.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_param_set_f32(&cfg, EPAC_PARAM_KO_SIGN, 0.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_param_set_f32(&cfg, EPAC_PARAM_FORCE_MAX, 1e-4f));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_set_f32(&cfg, EPAC_PARAM_FORCE_MAX, 0.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_param_set_f32(&cfg, EPAC_PARAM_MASS, 0.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_TABLE, 10.0f, cfg.model.mass_kg);   /* unchanged */
}

/* A mode outside the enum (3 = EPAC_MODE_COUNT, or 7) is checked right after
 * finiteness: it is the error named even when a range error follows. */
void test_mode_outside_the_enum_is_named_first(void)
{
    static const int modes[2] = {(int)EPAC_MODE_COUNT, 7};
    for (int i = 0; i < 2; i++) {
        epac_config_default_f32(&cfg);
        cfg.mode = (epac_mode_t)modes[i];
        cfg.gains.k_per_s = -1.0f;
        epac_param_id_t bad = EPAC_PARAM_NONE;
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_config_validate_f32(&cfg, &bad));
        TEST_ASSERT_EQUAL_INT(EPAC_PARAM_MODE, bad);
    }
}

/* dt beyond either end of [1e-5, 0.1] s is out of range, not "not
 * positive": it is > 0. */
void test_dt_outside_its_range_is_a_range_error(void)
{
    static const float dts[3] = {5.0e-6f, 0.5f, 2.0f};
    for (int i = 0; i < 3; i++) {
        epac_config_default_f32(&cfg);
        cfg.dt_s = dts[i];
        epac_param_id_t bad = EPAC_PARAM_NONE;
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_config_validate_f32(&cfg, &bad));
        TEST_ASSERT_EQUAL_INT(EPAC_PARAM_DT, bad);
    }
}

/* A - Lc is Hurwitz only for l1 > -(σ1 + σ2)/m: at the bound itself it has
 * an eigenvalue 0, and is refused. */
void test_l1_at_the_hurwitz_bound_is_unstable(void)
{
    cfg.gains.l1_per_s = -(cfg.model.sigma1_ns_per_m + cfg.model.sigma2_ns_per_m) /
                         cfg.model.mass_kg;
    epac_param_id_t bad = EPAC_PARAM_NONE;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_UNSTABLE, epac_config_validate_f32(&cfg, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_L1, bad);
}

/* dt |M(q)|_inf at q = σ0 v_max / f_m, from M as documented in
 * epac_observer.h, in double: for the paper's config (row 1 is the larger),
 * with the printed k_o sign (row 2 is), and with m = 4 kg (σ1/m != 1). */
void test_observer_step_number_by_hand(void)
{
    for (int c = 0; c < 3; c++) {
        epac_config_default_f32(&cfg);
        if (c == 1) {
            cfg.gains.ko_sign = -1.0f;
        } else if (c == 2) {
            cfg.model.mass_kg = 4.0f;
        }
        const double m = (double)cfg.model.mass_kg;
        const double s0 = (double)cfg.model.sigma0_n_per_m;
        const double s1 = (double)cfg.model.sigma1_ns_per_m;
        const double s2 = (double)cfg.model.sigma2_ns_per_m;
        const double sk = (double)cfg.gains.ko_sign * (double)cfg.gains.ko;
        const double q = s0 * (double)cfg.v_max_m_per_s / (double)cfg.model.fc_n;
        const double m11 = -(s1 + s2) / m - (double)cfg.gains.l1_per_s - sk * s1 / m;
        const double m12 = -s0 / m + q * s1 / m;
        const double m21 = 1.0 - (double)cfg.gains.l2 + sk;
        const double row1 = fabs(m11) + fabs(m12);
        const double row2 = fabs(m21) + q;
        TEST_ASSERT_TRUE((c == 1) ? (row2 > row1 + 1.0) : (row1 > row2 + 1.0));
        const double want = (double)cfg.dt_s * (row1 > row2 ? row1 : row2);
        TEST_ASSERT_DOUBLE_WITHIN(1e-5 * want, want, (double)epac_config_observer_step_number(&cfg));
    }
}

/* Setting the mode (the one integer field) changes the mode and nothing else. */
void test_set_mode_touches_only_the_mode(void)
{
    epac_config_f32_t before = cfg;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_set_f32(&cfg, EPAC_PARAM_MODE, 2.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_MODE_NONE, cfg.mode);
    before.mode = EPAC_MODE_NONE;
    TEST_ASSERT_EQUAL_MEMORY(&before, &cfg, sizeof(cfg));
}

#define PARAMS_C "firmware/src/epac_params_f32.c"

/* Programmer bugs trip EPAC_ASSERT: a NULL config or result pointer. */
void test_programmer_bugs_assert(void)
{
    float v = 0.0f;
    EXPECT_EPAC_ASSERT(PARAMS_C, epac_config_default_f32(NULL));
    EXPECT_EPAC_ASSERT(PARAMS_C, (void)epac_param_get_f32(NULL, EPAC_PARAM_MASS, &v));
    EXPECT_EPAC_ASSERT(PARAMS_C, (void)epac_param_get_f32(&cfg, EPAC_PARAM_MASS, NULL));
    EXPECT_EPAC_ASSERT(PARAMS_C, (void)epac_param_set_f32(NULL, EPAC_PARAM_MASS, 1.0f));
    EXPECT_EPAC_ASSERT(PARAMS_C, (void)epac_config_validate_f32(NULL, NULL));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_defaults_are_tables_1_and_2);
    RUN_TEST(test_defaults_validate_ok);
    RUN_TEST(test_bad_param_may_be_null);
    RUN_TEST(test_non_positive_fields_rejected);
    RUN_TEST(test_non_finite_fields_rejected);
    RUN_TEST(test_non_finite_wins_over_later_checks);
    RUN_TEST(test_fs_order);
    RUN_TEST(test_kba_range);
    RUN_TEST(test_ko_sign_range);
    RUN_TEST(test_force_max_range);
    RUN_TEST(test_robust_tuning_ranges);
    RUN_TEST(test_mode_range_in_struct);
    RUN_TEST(test_observer_gain_unstable);
    RUN_TEST(test_rate_too_slow_for_k);
    RUN_TEST(test_param_table_names_unique_and_findable);
    RUN_TEST(test_param_info_out_of_range);
    RUN_TEST(test_param_get_set_roundtrip);
    RUN_TEST(test_param_set_non_finite_refused);
    RUN_TEST(test_param_mode_set);
    RUN_TEST(test_param_unknown_id_refused);
    RUN_TEST(test_status_strings_distinct);
    RUN_TEST(test_adaptation_loop_bound);
    RUN_TEST(test_observer_step_bound);
    RUN_TEST(test_v_max_range_and_bounds);
    RUN_TEST(test_param_set_checks_the_range);
    RUN_TEST(test_programmer_bugs_assert);
    RUN_TEST(test_mode_outside_the_enum_is_named_first);
    RUN_TEST(test_dt_outside_its_range_is_a_range_error);
    RUN_TEST(test_l1_at_the_hurwitz_bound_is_unstable);
    RUN_TEST(test_observer_step_number_by_hand);
    RUN_TEST(test_set_mode_touches_only_the_mode);
    return UNITY_END();
}
