/*
 * test_pi.c - the PI velocity loop (firmware/src/epac_pi_f32.c) alone and
 * through the compensator (mode EPAC_MODE_PI): step values derived by hand,
 * the mid-period set-point of a mean velocity, anti-windup (conditional
 * integration and the clamp at the force limit), reset, the validation
 * bound of the sampled loop, and closed-loop bounds on a Coulomb plant.
 */
#include <math.h>
#include <string.h>
#include "unity.h"
#include "expect_assert.h"
#include "epac/epac_compensator.h"
#include "epac/epac_pi.h"

#define TOL_N 1.0e-3f     /* force [N]: float32 rounding of sums of ~1e3 N */
#define TOL_M 1.0e-9f     /* integral [m] */

void setUp(void);
void tearDown(void);
void test_first_steps_by_hand(void);
void test_mean_velocity_compares_with_the_mid_period_set_point(void);
void test_conditional_integration_while_clipped(void);
void test_integral_clamped_by_the_force_limit(void);
void test_reset_clears_the_integral_only(void);
void test_through_the_compensator_with_the_limit(void);
void test_validation_bound_of_the_sampled_loop(void);
void test_closed_loop_on_a_coulomb_plant(void);
void test_ki_zero_is_the_none_mode(void);
void test_programmer_bugs_assert(void);

static epac_config_f32_t cfg;
static epac_pi_f32_t pi;

void setUp(void)
{
    epac_config_default_f32(&cfg);
    cfg.mode = EPAC_MODE_PI;
    cfg.force_max_n = 0.0f;
    cfg.robust.vel_avg = 0.0f;   /* a sample */
}

void tearDown(void)
{
}

static float pstep(float v, float vd, float vd_dot, int8_t clipped)
{
    const epac_pi_in_f32_t in = {v, vd, vd_dot, 1.0e-3f, clipped};
    return epac_pi_step_f32(&pi, &in);
}

/* m = 10, k = 100, k_i = 9794, dt = 1 ms.
 * Step 1: v = 0, v_d = 1, v̇_d = 2: ṽ = -1, I = -1e-3,
 *   u = 10 (2 + 100 + 9794e-3) = 10 * 111.794 = 1117.94 N.
 * Step 2: v = 0.5, v_d = 1, v̇_d = 0: ṽ = -0.5, I = -1.5e-3,
 *   u = 10 (0 + 50 + 14.691) = 646.91 N.
 * Step 3: v = 1.2, v_d = 1: ṽ = 0.2, I = -1.3e-3,
 *   u = 10 (-20 + 12.7322) = -72.678 N. */
void test_first_steps_by_hand(void)
{
    epac_pi_init_f32(&pi, &cfg);
    TEST_ASSERT_FLOAT_WITHIN(TOL_N, 1117.94f, pstep(0.0f, 1.0f, 2.0f, 0));
    TEST_ASSERT_FLOAT_WITHIN(TOL_M, -1.0e-3f, pi.i_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_N, 646.91f, pstep(0.5f, 1.0f, 0.0f, 0));
    TEST_ASSERT_FLOAT_WITHIN(TOL_M, -1.5e-3f, pi.i_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_N, -72.678f, pstep(1.2f, 1.0f, 0.0f, 0));
    TEST_ASSERT_FLOAT_WITHIN(TOL_M, -1.3e-3f, pi.i_m);
    TEST_ASSERT_FLOAT_WITHIN(1.0e-6f, 0.2f, pi.vtilde_m_per_s);
    TEST_ASSERT_EQUAL_UINT32(0u, pi.counters.held);
}

/* A mean velocity describes the middle of the last period: it is compared
 * with v_d - v̇_d dt/2.  v = 0.995 (the mean over a ramp that reaches 1 at
 * the tick with slope 10 m/s^2) against v_d = 1: ṽ = 0.995 - (1 - 0.005) = 0. */
void test_mean_velocity_compares_with_the_mid_period_set_point(void)
{
    cfg.robust.vel_avg = 1.0f;
    epac_pi_init_f32(&pi, &cfg);
    const float u = pstep(0.995f, 1.0f, 10.0f, 0);
    TEST_ASSERT_FLOAT_WITHIN(1.0e-6f, 0.0f, pi.vtilde_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(0.01f, 100.0f, u);   /* m v̇_d alone */
    cfg.robust.vel_avg = 0.0f;                    /* a sample: the error shows */
    epac_pi_init_f32(&pi, &cfg);
    (void)pstep(0.995f, 1.0f, 10.0f, 0);
    TEST_ASSERT_FLOAT_WITHIN(1.0e-6f, -0.005f, pi.vtilde_m_per_s);
}

/* Clipped at +limit with ṽ < 0 (the error would raise u further): the
 * integral holds; with ṽ > 0 it moves (unwinds); mirrored at -limit. */
void test_conditional_integration_while_clipped(void)
{
    epac_pi_init_f32(&pi, &cfg);
    (void)pstep(0.0f, 1.0f, 0.0f, 0);
    const float i0 = pi.i_m;
    (void)pstep(0.0f, 1.0f, 0.0f, +1);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, i0, pi.i_m);
    TEST_ASSERT_EQUAL_UINT32(1u, pi.counters.held);
    (void)pstep(2.0f, 1.0f, 0.0f, +1);            /* ṽ = +1: unwinds */
    TEST_ASSERT_FLOAT_WITHIN(TOL_M, i0 + 1.0e-3f, pi.i_m);
    (void)pstep(2.0f, 1.0f, 0.0f, -1);            /* at -limit, ṽ > 0 holds */
    TEST_ASSERT_FLOAT_WITHIN(TOL_M, i0 + 1.0e-3f, pi.i_m);
    (void)pstep(0.0f, 1.0f, 0.0f, -1);            /* ṽ < 0 unwinds */
    TEST_ASSERT_FLOAT_WITHIN(TOL_M, i0, pi.i_m);
    TEST_ASSERT_EQUAL_UINT32(2u, pi.counters.held);
}

/* With force_max = 100 N the integral alone never asks for more:
 * |I| <= 100 / (10 * 9794) = 1.0210e-3 m. */
void test_integral_clamped_by_the_force_limit(void)
{
    cfg.force_max_n = 100.0f;
    epac_pi_init_f32(&pi, &cfg);
    const float i_max = 100.0f / (10.0f * 9794.0f);
    TEST_ASSERT_FLOAT_WITHIN(1.0e-9f, i_max, pi.i_max_m);
    for (int n = 0; n < 50; n++) {
        (void)pstep(-1.0f, 0.0f, 0.0f, 0);        /* ṽ = -1 for 50 ms: -0.05 m unclamped */
    }
    TEST_ASSERT_FLOAT_WITHIN(1.0e-9f, -i_max, pi.i_m);
    TEST_ASSERT_EQUAL_UINT32(49u, pi.counters.clamped);   /* from the 2nd step on */
    /* u = 10 (0 + 100 * 1 + 9794 i_max) = 1000 + 100 N */
    TEST_ASSERT_FLOAT_WITHIN(TOL_N, 1100.0f, pstep(-1.0f, 0.0f, 0.0f, 0));
    cfg.force_max_n = 0.0f;                       /* no limit: no clamp */
    epac_pi_init_f32(&pi, &cfg);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, pi.i_max_m);
    for (int n = 0; n < 50; n++) {
        (void)pstep(-1.0f, 0.0f, 0.0f, 0);
    }
    TEST_ASSERT_FLOAT_WITHIN(1.0e-6f, -0.05f, pi.i_m);
}

void test_reset_clears_the_integral_only(void)
{
    epac_pi_init_f32(&pi, &cfg);
    (void)pstep(0.0f, 1.0f, 0.0f, +1);
    (void)pstep(0.0f, 1.0f, 0.0f, 0);
    epac_pi_reset_f32(&pi);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, pi.i_m);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, pi.vtilde_m_per_s);
    TEST_ASSERT_EQUAL_UINT32(1u, pi.counters.held);   /* diagnostics kept */
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 9794.0f, pi.ki_per_s2);
}

/* Through the compensator: the force is clipped to force_max, counted, and
 * the next step is told (its integration held while the error would wind);
 * the estimator outputs are 0 in this mode; reset clears the integral. */
void test_through_the_compensator_with_the_limit(void)
{
    cfg.force_max_n = 200.0f;
    epac_compensator_f32_t comp;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    epac_comp_out_f32_t out;
    const epac_comp_in_f32_t in = {0.0f, 1.0f, 0.0f, 1.0e-3f};
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_step_f32(&comp, &in, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_N, 10.0f * (100.0f + 9.794f), out.u_cmd_n);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 200.0f, out.u_n);
    TEST_ASSERT_TRUE(out.saturated);
    TEST_ASSERT_EQUAL_UINT32(1u, comp.counters.saturations);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, out.alpha_hat);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, out.zhat_m);
    TEST_ASSERT_FLOAT_WITHIN(1.0e-6f, -1.0f, out.vtilde_m_per_s);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_step_f32(&comp, &in, &out));
    TEST_ASSERT_EQUAL_UINT32(1u, comp.pi.counters.held);
    TEST_ASSERT_EQUAL_UINT32(1u, epac_compensator_frozen_count(&comp));
    TEST_ASSERT_FLOAT_WITHIN(TOL_M, -1.0e-3f, comp.pi.i_m);
    epac_compensator_reset_f32(&comp);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, comp.pi.i_m);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, comp.out.alpha_hat);
}

/* k_i dt^2 < 4 - 2 k dt: at k = 100, dt = 1 ms, k_i < 3.8e6 1/s^2. */
void test_validation_bound_of_the_sampled_loop(void)
{
    epac_param_id_t bad = EPAC_PARAM_NONE;
    cfg.gains.ki_per_s2 = 3.79e6f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_config_validate_f32(&cfg, &bad));
    cfg.gains.ki_per_s2 = 3.81e6f;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_UNSTABLE, epac_config_validate_f32(&cfg, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_KI, bad);
    cfg.gains.ki_per_s2 = -1.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_config_validate_f32(&cfg, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_KI, bad);
    cfg.gains.ki_per_s2 = 0.0f;                   /* no integral: a P loop */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_config_validate_f32(&cfg, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_KI, epac_param_find("ki"));
    float ki = 0.0f;
    epac_config_default_f32(&cfg);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_get_f32(&cfg, EPAC_PARAM_KI, &ki));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 9794.0f, ki);
}

/* A 10 kg mass with 50 N of Coulomb friction, v_d = 0.5 sin(3 t), 1 kHz
 * (Euler, force held): the integral absorbs the friction between the
 * reversals, so the PI tracks clearly better than without it (k_i = 0), and
 * over 4 s the force stays bounded. */
void test_closed_loop_on_a_coulomb_plant(void)
{
    float rms[2];
    const float kis[2] = {9794.0f, 0.0f};
    for (int c = 0; c < 2; c++) {
        cfg.gains.ki_per_s2 = kis[c];
        epac_compensator_f32_t comp;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
        float v = 0.0f;
        double sum = 0.0;
        int n_sum = 0;
        float u_max = 0.0f;
        for (int n = 0; n < 4000; n++) {
            const float t = (float)n * 1.0e-3f;
            const epac_comp_in_f32_t in = {v, 0.5f * sinf(3.0f * t), 1.5f * cosf(3.0f * t), 1.0e-3f};
            epac_comp_out_f32_t out;
            TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_step_f32(&comp, &in, &out));
            u_max = fmaxf(u_max, fabsf(out.u_n));
            for (int sub = 0; sub < 10; sub++) {
                const float f = (v > 0.0f) ? 50.0f : ((v < 0.0f) ? -50.0f : 0.0f);
                const float f_eff = (v == 0.0f && fabsf(out.u_n) < 50.0f) ? out.u_n : f;
                v += 1.0e-4f * (out.u_n - f_eff) / 10.0f;
            }
            if (t >= 1.0f) {
                const float e = v - 0.5f * sinf(3.0f * (t + 1.0e-3f));
                sum += (double)(e * e);
                n_sum++;
            }
        }
        rms[c] = (float)sqrt(sum / n_sum);
        TEST_ASSERT_TRUE(u_max < 2000.0f);
    }
    TEST_ASSERT_TRUE(rms[0] < 0.5f * rms[1]);
    TEST_ASSERT_TRUE(rms[0] < 0.02f);
}

/* k_i = 0 is the none mode's law exactly: m (v̇_d - k ṽ). */
void test_ki_zero_is_the_none_mode(void)
{
    cfg.gains.ki_per_s2 = 0.0f;
    epac_compensator_f32_t a;
    epac_compensator_f32_t b;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&a, &cfg, NULL));
    cfg.mode = EPAC_MODE_NONE;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&b, &cfg, NULL));
    for (int n = 0; n < 100; n++) {
        const float t = (float)n * 1.0e-3f;
        const epac_comp_in_f32_t in = {0.3f * cosf(7.0f * t), sinf(5.0f * t), 5.0f * cosf(5.0f * t),
                                       1.0e-3f};
        epac_comp_out_f32_t oa;
        epac_comp_out_f32_t ob;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_step_f32(&a, &in, &oa));
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_step_f32(&b, &in, &ob));
        TEST_ASSERT_FLOAT_WITHIN(1.0e-3f, ob.u_n, oa.u_n);
    }
}

#define PI_C "firmware/src/epac_pi_f32.c"

void test_programmer_bugs_assert(void)
{
    epac_pi_init_f32(&pi, &cfg);
    const epac_pi_in_f32_t in = {0.0f, 0.0f, 0.0f, 1.0e-3f, 0};
    EXPECT_EPAC_ASSERT(PI_C, epac_pi_init_f32(NULL, &cfg));
    EXPECT_EPAC_ASSERT(PI_C, epac_pi_init_f32(&pi, NULL));
    EXPECT_EPAC_ASSERT(PI_C, epac_pi_reset_f32(NULL));
    EXPECT_EPAC_ASSERT(PI_C, (void)epac_pi_step_f32(NULL, &in));
    EXPECT_EPAC_ASSERT(PI_C, (void)epac_pi_step_f32(&pi, NULL));
    cfg.gains.ki_per_s2 = -1.0f;                  /* an unvalidated config */
    EXPECT_EPAC_ASSERT(PI_C, epac_pi_init_f32(&pi, &cfg));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_first_steps_by_hand);
    RUN_TEST(test_mean_velocity_compares_with_the_mid_period_set_point);
    RUN_TEST(test_conditional_integration_while_clipped);
    RUN_TEST(test_integral_clamped_by_the_force_limit);
    RUN_TEST(test_reset_clears_the_integral_only);
    RUN_TEST(test_through_the_compensator_with_the_limit);
    RUN_TEST(test_validation_bound_of_the_sampled_loop);
    RUN_TEST(test_closed_loop_on_a_coulomb_plant);
    RUN_TEST(test_ki_zero_is_the_none_mode);
    RUN_TEST(test_programmer_bugs_assert);
    return UNITY_END();
}
