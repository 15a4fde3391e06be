/*
 * test_controller.c - the computed-force controller of eq. (16) and its two
 * baselines (firmware/src/epac_controller_f32.c), against values worked out
 * by hand with the paper's defaults: m = 10 kg, k = 100 1/s, σ0 = 100 N/m,
 * σ1 = 10 N s/m, σ1 + σ2 = 10.4 N s/m.
 *
 *   adaptive: u = m (v̇_d - k ṽ) + (σ1 + σ2) v + σ0 ẑ - σ1 α̂ ẑ ρ,  ṽ = v - v_d
 *   viscous:  u = m (v̇_d - k ṽ) + (σ1 + σ2) v
 *   none:     u = m (v̇_d - k ṽ)
 */
#include "unity.h"
#include "expect_assert.h"

#include <math.h>

#include "epac/epac_params.h"
#include "epac/epac_friction.h"
#include "epac/epac_controller.h"

/* Tolerances, named by what they cover. */
#define TOL_FORCE_N  1e-3f   /* hand-computed forces up to ~500 N */
#define TOL_COEF     1e-6f   /* coefficients copied at init */

void setUp(void);
void tearDown(void);
void test_init_coefficients(void);
void test_adaptive_by_hand(void);
void test_viscous_by_hand(void);
void test_none_by_hand(void);
void test_rho_from_friction_model(void);
void test_zero_velocity_alpha_term_vanishes(void);
void test_sign_change_of_v(void);
void test_modes_differ_only_by_their_terms(void);
void test_programmer_bugs_assert(void);

static epac_config_f32_t cfg;
static epac_controller_f32_t C;
static epac_friction_f32_t F;

void setUp(void)
{
    epac_config_default_f32(&cfg);
    epac_controller_init_f32(&C, &cfg);
    epac_friction_init_f32(&F, &cfg.model);
}

void tearDown(void)
{
}

static void use_mode(epac_mode_t mode)
{
    cfg.mode = mode;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_config_validate_f32(&cfg, NULL));
    epac_controller_init_f32(&C, &cfg);
}

void test_init_coefficients(void)
{
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 10.0f, C.mass_kg);
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 100.0f, C.k_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 10.4f, C.sigma12_ns_per_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 100.0f, C.sigma0_n_per_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 10.0f, C.sigma1_ns_per_m);
    TEST_ASSERT_EQUAL_INT(EPAC_MODE_ADAPTIVE, C.mode);
}

/* Point A: v = 1, v_d = 1.1, v̇_d = 2, ẑ = 0.3, α̂ = 0.5, ρ = 2 (= ρ(1)).
 *   ṽ = -0.1; m (v̇_d - k ṽ) = 10 (2 + 10) = 120
 *   (σ1+σ2) v = 10.4;  σ0 ẑ = 30;  σ1 α̂ ẑ ρ = 10 * 0.5 * 0.3 * 2 = 3
 *   adaptive 120 + 10.4 + 30 - 3 = 157.4; viscous 130.4; none 120
 * Point B: v = -2, v_d = -1.5, v̇_d = -3, ẑ = -0.4, α̂ = 1.2, ρ = 4 (= ρ(-2)).
 *   ṽ = -0.5; m (v̇_d - k ṽ) = 10 (-3 + 50) = 470
 *   (σ1+σ2) v = -20.8;  σ0 ẑ = -40;  σ1 α̂ ẑ ρ = 10 * 1.2 * (-0.4) * 4 = -19.2
 *   adaptive 470 - 20.8 - 40 + 19.2 = 428.4; viscous 449.2; none 470
 * Point C: v = 0.2, v_d = 0, v̇_d = 0, ẑ = 0.1, α̂ = -0.5, ρ = 0.4 (= ρ(0.2)).
 *   ṽ = 0.2; m (0 - 20) = -200;  2.08;  10;  σ1 α̂ ẑ ρ = 10 (-0.5)(0.1)(0.4) = -0.2
 *   adaptive -200 + 2.08 + 10 + 0.2 = -187.72; viscous -197.92; none -200 */
typedef struct {
    float v, vd, vd_dot, zhat, alpha_hat, rho;
    float u_adaptive, u_viscous, u_none;
} point_t;

static const point_t POINTS[] = {
    {1.0f, 1.1f, 2.0f, 0.3f, 0.5f, 2.0f, 157.4f, 130.4f, 120.0f},
    {-2.0f, -1.5f, -3.0f, -0.4f, 1.2f, 4.0f, 428.4f, 449.2f, 470.0f},
    {0.2f, 0.0f, 0.0f, 0.1f, -0.5f, 0.4f, -187.72f, -197.92f, -200.0f},
};
#define N_POINTS (sizeof(POINTS) / sizeof(POINTS[0]))

static float step_point(const point_t *p)
{
    return epac_controller_step_f32(&C, p->v, p->vd, p->vd_dot, p->zhat,
                                    p->alpha_hat, p->rho);
}

void test_adaptive_by_hand(void)
{
    use_mode(EPAC_MODE_ADAPTIVE);
    for (unsigned i = 0; i < N_POINTS; i++) {
        TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, POINTS[i].u_adaptive, step_point(&POINTS[i]));
    }
}

void test_viscous_by_hand(void)
{
    use_mode(EPAC_MODE_VISCOUS);
    for (unsigned i = 0; i < N_POINTS; i++) {
        TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, POINTS[i].u_viscous, step_point(&POINTS[i]));
    }
}

void test_none_by_hand(void)
{
    use_mode(EPAC_MODE_NONE);
    for (unsigned i = 0; i < N_POINTS; i++) {
        TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, POINTS[i].u_none, step_point(&POINTS[i]));
    }
}

void test_rho_from_friction_model(void)
{
    /* the ρ values used above are those of the model: ρ(v) = σ0|v|/f_m for
     * |v| >> v_s: ρ(1) = 2, ρ(-2) = 4, ρ(0.2) = 0.4 1/s */
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 2.0f, epac_rho_f32(&F, 1.0f));
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 4.0f, epac_rho_f32(&F, -2.0f));
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 0.4f, epac_rho_f32(&F, 0.2f));
    /* and the controller with the model's ρ gives point A */
    use_mode(EPAC_MODE_ADAPTIVE);
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 157.4f,
                             epac_controller_step_f32(&C, 1.0f, 1.1f, 2.0f, 0.3f, 0.5f,
                                                      epac_rho_f32(&F, 1.0f)));
}

void test_zero_velocity_alpha_term_vanishes(void)
{
    /* v = 0: ρ(0) = 0, so σ1 α̂ ẑ ρ = 0 for any α̂, and (σ1+σ2) v = 0.
     * v_d = 0.5, v̇_d = 0, ẑ = 0.2: u = 10 (0 - 100 (-0.5)) + 100 * 0.2 = 520 */
    const float rho0 = epac_rho_f32(&F, 0.0f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 0.0f, rho0);
    static const float alphas[] = {0.0f, 0.5f, 5.0f, -3.0f};
    for (unsigned i = 0; i < sizeof(alphas) / sizeof(alphas[0]); i++) {
        TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 520.0f,
                                 epac_controller_step_f32(&C, 0.0f, 0.5f, 0.0f, 0.2f,
                                                          alphas[i], rho0));
    }
}

void test_sign_change_of_v(void)
{
    /* v_d = 0, v̇_d = 0, ẑ = 0.1, α̂ = 0.5; ρ(±0.5) = 100 * 0.5 / 50 = 1 (even in v)
     *   v = +0.5: -500 + 5.2 + 10 - 10*0.5*0.1*1 = -485.3
     *   v = -0.5: +500 - 5.2 + 10 - 0.5           =  504.3
     * ρ is even, so the α̂ term keeps the sign of ẑ across the sign change */
    const float rp = epac_rho_f32(&F, 0.5f);
    const float rn = epac_rho_f32(&F, -0.5f);
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 1.0f, rp);
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 1.0f, rn);
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, -485.3f,
                             epac_controller_step_f32(&C, 0.5f, 0.0f, 0.0f, 0.1f, 0.5f, rp));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 504.3f,
                             epac_controller_step_f32(&C, -0.5f, 0.0f, 0.0f, 0.1f, 0.5f, rn));
    /* through v = 0 the force is continuous: at v = ±1e-6 it is within
     * m k 1e-6 + 10.4e-6 + σ1 α̂ ẑ ρ(1e-6) (~1e-3 N) of the value at v = 0 (10 N) */
    const float u0 = epac_controller_step_f32(&C, 0.0f, 0.0f, 0.0f, 0.1f, 0.5f,
                                              epac_rho_f32(&F, 0.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 10.0f, u0);
    const float up = epac_controller_step_f32(&C, 1.0e-6f, 0.0f, 0.0f, 0.1f, 0.5f,
                                              epac_rho_f32(&F, 1.0e-6f));
    const float un = epac_controller_step_f32(&C, -1.0e-6f, 0.0f, 0.0f, 0.1f, 0.5f,
                                              epac_rho_f32(&F, -1.0e-6f));
    TEST_ASSERT_FLOAT_WITHIN(2.0f * TOL_FORCE_N, u0, up);
    TEST_ASSERT_FLOAT_WITHIN(2.0f * TOL_FORCE_N, u0, un);
}

void test_modes_differ_only_by_their_terms(void)
{
    /* adaptive - viscous = σ0 ẑ - σ1 α̂ ẑ ρ; viscous - none = (σ1+σ2) v */
    for (unsigned i = 0; i < N_POINTS; i++) {
        const point_t *p = &POINTS[i];
        use_mode(EPAC_MODE_ADAPTIVE);
        const float ua = step_point(p);
        use_mode(EPAC_MODE_VISCOUS);
        const float uv = step_point(p);
        use_mode(EPAC_MODE_NONE);
        const float un = step_point(p);
        TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N,
                                 100.0f * p->zhat - 10.0f * p->alpha_hat * p->zhat * p->rho,
                                 ua - uv);
        TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 10.4f * p->v, uv - un);
    }
}

#define CTRL_C "firmware/src/epac_controller_f32.c"

/* Programmer bugs trip EPAC_ASSERT: a NULL instance or config. */
void test_programmer_bugs_assert(void)
{
    EXPECT_EPAC_ASSERT(CTRL_C, epac_controller_init_f32(NULL, &cfg));
    EXPECT_EPAC_ASSERT(CTRL_C, epac_controller_init_f32(&C, NULL));
    EXPECT_EPAC_ASSERT(CTRL_C, (void)epac_controller_step_f32(NULL, 0.0f, 0.0f, 0.0f, 0.0f,
                                                              1.0f, 0.0f));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_init_coefficients);
    RUN_TEST(test_adaptive_by_hand);
    RUN_TEST(test_viscous_by_hand);
    RUN_TEST(test_none_by_hand);
    RUN_TEST(test_rho_from_friction_model);
    RUN_TEST(test_zero_velocity_alpha_term_vanishes);
    RUN_TEST(test_sign_change_of_v);
    RUN_TEST(test_modes_differ_only_by_their_terms);
    RUN_TEST(test_programmer_bugs_assert);
    return UNITY_END();
}
