/*
 * test_robust.c - the robust mode's estimator and law (firmware/src/
 * epac_robust_f32.c, equations and discretization in epac_robust.h):
 * coefficients, α(ẑ, v) against the friction module, the first two steps by
 * hand, steady sliding, the sensitivities, the freezes (clipped force, slow
 * motion), the encoder correction, projection under adversarial inputs,
 * reset / unprime, and a run in two halves.
 *
 * Defaults (epac_defaults.h, paper Table 1): m = 10, σ0 = 100, f_m = 50,
 * f_M = 200, σ1 = 10, σ2 = 0.4, k_ba = 0.7169, v_s = 1e-3, k = 100, l_o = 50,
 * gains (m, σ0, f_m, σ1, σ2) = (0.02, 0.5, 1, 0.6, 1) 1/(N m), box [0.5, 2],
 * v_on = 0.01 m/s, vel_avg = 0; dt = 1 ms.  Scaled gains γ θ0^2:
 * m 0.02*100 = 2, σ0 0.5*1e4 = 5000, f_m 1*2500 = 2500, σ1 0.6*100 = 60,
 * σ2 1*0.16 = 0.16.
 */
#include "unity.h"

#include <math.h>
#include <stdio.h>
#include <stdint.h>
#include <string.h>

#include "epac/epac_params.h"
#include "epac/epac_friction.h"
#include "epac/epac_robust.h"
#include "expect_assert.h"

/* Tolerances, named by what they cover. */
#define TOL_COEF 1e-6f       /* coefficients computed at init (relative 1e-7) */
#define TOL_FORCE_N 2e-4f    /* hand-computed forces of O(500 N): float32 rounding */
#define TOL_STATE 1e-6f      /* hand-computed states of O(1) */
#define TOL_PARAM 1e-6f      /* one adaptation step of O(10) parameters */
#define TOL_ALPHA 1e-6f      /* polynomial blend vs sinf (error < 1.4e-8 + rounding) */
#define TOL_IDENTICAL 0.0f   /* same operations in the same order */

void setUp(void);
void tearDown(void);
void test_init_coefficients(void);
void test_alpha_matches_the_friction_module(void);
void test_alpha_by_hand(void);
void test_first_step_by_hand(void);
void test_second_step_by_hand(void);
void test_steady_sliding_by_hand(void);
void test_presliding_sensitivities(void);
void test_clipped_force_freezes_adaptation(void);
void test_slow_motion_freezes_adaptation(void);
void test_encoder_mean_velocity_by_hand(void);
void test_encoder_predictor_rate_is_the_mean_speed_by_hand(void);
void test_feed_forward_hold_correction_and_minmod(void);
void test_projection_holds_under_adversarial_inputs(void);
void test_zero_gains_keep_the_model(void);
void test_box_compare_is_the_float_compare(void);
void test_gprime_is_the_derivative_of_alpha_r(void);
void test_stribeck_level_at_low_speed(void);
void test_adaptation_runs_at_exactly_v_on(void);
void test_bristle_force_beyond_f_max_is_clipped_on_its_side(void);
void test_adaptation_step_with_every_sensitivity(void);
void test_projection_at_the_bounds(void);
void test_unprimed_step_after_a_lost_sample_by_hand(void);
void test_reset_equals_a_fresh_instance(void);
void test_bristle_step_in_sliding_by_hand(void);
void test_a_stiff_bristle_lands_on_its_steady_state(void);
void test_reset_and_unprime(void);
void test_two_halves_equal_one_run(void);
void test_programmer_bugs_assert(void);
void test_monitor_and_integral_follow_a_bias(void);
void test_monitor_ignores_a_zero_mean_error(void);
void test_integral_held_while_clipped_and_leaks_without_evidence(void);
void test_integral_coefficients_and_the_leak_by_hand(void);
void test_the_axis_keeps_its_own_damping(void);

static epac_config_f32_t cfg;
static epac_robust_f32_t R;

void setUp(void)
{
    epac_config_default_f32(&cfg);
    cfg.mode = EPAC_MODE_ROBUST;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_config_validate_f32(&cfg, NULL));
    epac_robust_init_f32(&R, &cfg);
}

void tearDown(void)
{
}

/* Every adaptation gain 0 in cfg: the estimates stay at the model. */
static void zero_gains(void)
{
    cfg.robust.g_mass = 0.0f;
    cfg.robust.g_sigma0 = 0.0f;
    cfg.robust.g_fc = 0.0f;
    cfg.robust.g_sigma1 = 0.0f;
    cfg.robust.g_sigma2 = 0.0f;
}

static epac_status_t step(epac_robust_f32_t *S, float y, float vd, float vd_dot, float u_applied,
                          bool clipped, epac_robust_out_f32_t *out)
{
    const epac_robust_in_f32_t in = {
        .y_m_per_s = y,
        .vd_m_per_s = vd,
        .vd_dot_m_per_s2 = vd_dot,
        .dt_s = 1.0e-3f,
        .u_applied_n = u_applied,
        .clipped = clipped,
    };
    return epac_robust_step_f32(S, &in, out);
}

/* n steps of R at v = v_d = v (v̇_d = 0), each told that its own command
 * was applied; *u is the last command */
static void hold_speed(float v, int n, float *u, epac_robust_out_f32_t *out)
{
    for (int k = 0; k < n; k++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, v, v, 0.0f, *u, false, out));
        *u = out->u_cmd_n;
    }
}

void test_init_coefficients(void)
{
    static const float theta0[EPAC_ROB_NPAR] = {10.0f, 100.0f, 50.0f, 10.0f, 0.4f};
    static const float gain[EPAC_ROB_NPAR] = {2.0f, 5000.0f, 2500.0f, 60.0f, 0.16f};
    for (int i = 0; i < EPAC_ROB_NPAR; i++) {
        TEST_ASSERT_FLOAT_WITHIN(TOL_COEF * theta0[i], theta0[i], R.theta0[i]);
        TEST_ASSERT_FLOAT_WITHIN(TOL_COEF * theta0[i], theta0[i], R.theta[i]);
        TEST_ASSERT_FLOAT_WITHIN(TOL_COEF * gain[i], gain[i], R.gain[i]);
        TEST_ASSERT_FLOAT_WITHIN(TOL_COEF * theta0[i], 0.5f * theta0[i], R.lo_bound[i]);
        TEST_ASSERT_FLOAT_WITHIN(TOL_COEF * theta0[i], 2.0f * theta0[i], R.hi_bound[i]);
    }
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF * 150.0f, 150.0f, R.dfs_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF * 1000.0f, 1000.0f, R.inv_vs_s_per_m);
    /* 1 / (1 - 0.7169) = 3.532320... */
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF * 4.0f, 3.5323207f, R.inv_1m_kba);
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 100.0f, R.k_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 50.0f, R.lo_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 0.01f, R.v_on_m_per_s);
    TEST_ASSERT_FALSE(R.vel_avg);
    TEST_ASSERT_FALSE(R.primed);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, R.s_n);
    TEST_ASSERT_EQUAL_UINT32(0u, R.counters.adapt_steps);
    /* vel_avg and the box follow the config */
    cfg.robust.vel_avg = 1.0f;
    cfg.robust.p_min = 0.8f;
    cfg.robust.p_max = 1.25f;
    epac_robust_init_f32(&R, &cfg);
    TEST_ASSERT_TRUE(R.vel_avg);
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF * 10.0f, 8.0f, R.lo_bound[EPAC_ROB_MASS]);
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF * 50.0f, 62.5f, R.hi_bound[EPAC_ROB_FC]);
}

/* α(s = σ0 z, v) of the robust mode is eqs. (6)-(7) as the friction module
 * evaluates them (epac_alpha_f32 on z), over both signs, pre-sliding, the
 * blend (polynomial vs sinf) and sliding, at velocities from the Stribeck
 * region to 10 m/s. */
void test_alpha_matches_the_friction_module(void)
{
    epac_friction_f32_t fr;
    epac_friction_init_f32(&fr, &cfg.model);
    static const float vs[] = {-10.0f, -0.5f, -1.0e-3f, -1.0e-4f, 1.0e-4f, 5.0e-4f, 2.0e-3f, 1.0f, 10.0f};
    int blended = 0;
    for (size_t i = 0; i < sizeof(vs) / sizeof(vs[0]); i++) {
        const float v = vs[i];
        const float f_level = epac_fss_mag_f32(&fr, v);
        for (int k = -120; k <= 120; k++) {
            const float z = 0.01f * (float)k * f_level / 100.0f;  /* |z| up to 1.2 z_ss */
            float gp = -1.0f;
            const float a = epac_robust_alpha_f32(&R, 100.0f * z, v, 1.0f / f_level, &gp);
            const float ref = epac_alpha_f32(&fr, z, v);
            TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, ref, a);
            TEST_ASSERT_TRUE(a >= 0.0f && a <= 1.0f);
            TEST_ASSERT_TRUE(gp >= 0.0f);
            blended += (a > 0.0f && a < 1.0f);
        }
    }
    TEST_ASSERT_TRUE(blended > 50);   /* the blend was exercised */
}

/* F = 50 N (v = 1 m/s, the Stribeck bump is e^-1e6), r = s/F:
 *   r = k_ba -> 0, r = 1 -> 1 (G' = 1), opposite signs and s = 0 -> 0;
 *   w = 1/2 (r = (1 + k_ba)/2 = 0.85845): α = 1/2, G' = 1/2 + r (π/2) / (1 - k_ba)
 *     = 0.5 + 0.85845 * 1.5707963 * 3.5323207 = 5.2631583;
 *   w = 1/4 (r = k_ba + (1 - k_ba)/4 = 0.787675): α = 1/2 - sin(π/4)/2 = 0.1464466. */
void test_alpha_by_hand(void)
{
    const float inv_f = 1.0f / 50.0f;
    float gp = -1.0f;
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.0f, epac_robust_alpha_f32(&R, 0.7169f * 50.0f, 1.0f, inv_f, &gp));
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.0f, gp);
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 1.0f, epac_robust_alpha_f32(&R, 50.0f, 1.0f, inv_f, &gp));
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 1.0f, gp);
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 1.0f, epac_robust_alpha_f32(&R, -60.0f, -1.0f, inv_f, &gp));
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.0f, epac_robust_alpha_f32(&R, 45.0f, -1.0f, inv_f, &gp));
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.0f, gp);
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.0f, epac_robust_alpha_f32(&R, 0.0f, 1.0f, inv_f, &gp));
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.0f, epac_robust_alpha_f32(&R, 45.0f, 0.0f, inv_f, &gp));
    const float r_half = 0.5f * (1.0f + 0.7169f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.5f, epac_robust_alpha_f32(&R, r_half * 50.0f, 1.0f, inv_f, &gp));
    TEST_ASSERT_FLOAT_WITHIN(5e-6f, 5.2631583f, gp);
    const float r_q = 0.7169f + 0.25f * (1.0f - 0.7169f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.1464466f,
                             epac_robust_alpha_f32(&R, -r_q * 50.0f, -1.0f, inv_f, &gp));
}

/* First step after reset (no previous sample): y = 1, v_d = 1.5, v̇_d = 2.
 * s = 0 -> α = 0, ż = v = 1, ṽ = -0.5, a_ff = v̇_d = 2 (no change of v̇_d
 * yet); the axis's damping left to it: ∂ż/∂v = 1 - α |r| = 1, so
 * (σ1 + σ2) / m = 1.04 1/s joins k: a_cmd = 2 - (100 + 1.04) (-0.5) = 52.52;
 * f̂ = σ1 ż + σ2 v = 10.4 N, f̄ = f̂ + dt/2 (σ0 ż + σ2 a_cmd) = 10.4 +
 * 0.0005 (100 + 21.008) = 10.460504 N, u = m a_cmd + f̄ = 525.2 + 10.460504
 * = 535.660504 N (with the damping cancelled it would be a_cmd 52,
 * 530.4604 N); v̂ = v, e_o = 0. */
void test_first_step_by_hand(void)
{
    epac_robust_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 1.0f, 1.5f, 2.0f, 0.0f, false, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 535.660504f, out.u_cmd_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 1.0f, out.v_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 1.0f, out.vhat_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, out.e_o_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, out.zhat_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, out.alpha);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, -0.5f, out.vtilde_m_per_s);
    TEST_ASSERT_TRUE(R.primed);
    TEST_ASSERT_EQUAL_UINT32(0u, R.counters.adapt_steps);   /* nothing to adapt from yet */
}

/* Second step, y = 1.1, same set-point, the force of step 1 applied:
 *  v̂ = 1 + dt (a_cmd,1 + l_o e_o,1) = 1 + 0.001 * 52.52 = 1.05252,
 *  e_o = 0.04748; adaptation with the sensitivities of the period: the
 *  mass's is the mean acceleration the predictor integrated, a = 52.52;
 *  step 1's ż = 1, v = 1, ψ = 0.  Normalization: Σ γθ0² s² = 2*52.52² +
 *  60*1 + 0.16*1 = 5576.8608 against m̂ l_o² = 25000, factor
 *  25000/30576.8608 = 0.8176117, so the step gain is dt e_o 0.8176117 =
 *  3.8820205e-5 and
 *   m̂  = 10  - 3.8820205e-5 * 2    * 52.52 = 9.9959223
 *   σ̂1 = 10  - 3.8820205e-5 * 60   * 1     = 9.9976708
 *   σ̂2 = 0.4 - 3.8820205e-5 * 0.16 * 1     = 0.3999938;  σ̂0, f̂_m unchanged (ψ = 0);
 *  bristle: v̄ = 1.05, s = σ0 dt v̄ = 0.105 N (r = 0.0021, pre-sliding, α = 0),
 *   ẑ = 0.00105 m, ψ_σ = dt (ż0 + ż1)/2 = 0.00105 m;
 *  ṽ = -0.4, a_cmd = 2 + 0.4 (100 + (σ̂1 + σ̂2)/m̂) = 42.4160762, ż = 1.1,
 *  Δż = 0.1, f̂ = 0.105 + 1.1 (σ̂1 + σ̂2) = 11.5424310,
 *  f̄ = f̂ + 0.0005 (100 * 1.1 + a_cmd σ̂2) + 0.5 σ̂1 * 0.1 = 12.1057977,
 *  u = a_cmd m̂ + f̄ = 436.0936012 N. */
void test_second_step_by_hand(void)
{
    epac_robust_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 1.0f, 1.5f, 2.0f, 0.0f, false, &out));
    const float u1 = out.u_cmd_n;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 1.1f, 1.5f, 2.0f, u1, false, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 1.05252f, out.vhat_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.04748f, out.e_o_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_PARAM, 9.9959223f, R.theta[EPAC_ROB_MASS]);
    TEST_ASSERT_FLOAT_WITHIN(TOL_PARAM, 100.0f, R.theta[EPAC_ROB_SIGMA0]);
    TEST_ASSERT_FLOAT_WITHIN(TOL_PARAM, 50.0f, R.theta[EPAC_ROB_FC]);
    TEST_ASSERT_FLOAT_WITHIN(TOL_PARAM, 9.9976708f, R.theta[EPAC_ROB_SIGMA1]);
    TEST_ASSERT_FLOAT_WITHIN(1e-7f, 0.3999938f, R.theta[EPAC_ROB_SIGMA2]);   /* ulp(0.4) = 3e-8 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.105f, R.s_n);
    TEST_ASSERT_FLOAT_WITHIN(1e-8f, 0.00105f, out.zhat_m);
    TEST_ASSERT_FLOAT_WITHIN(1e-8f, 0.00105f, R.psi_sigma0_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, R.psi_fc);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, out.alpha);
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 436.0936012f, out.u_cmd_n);
    TEST_ASSERT_EQUAL_UINT32(1u, R.counters.adapt_steps);
    TEST_ASSERT_EQUAL_UINT32(0u, R.counters.proj_hits);
}

/* Constant v = v_d = 2 m/s, v̇_d = 0, each step told that its own command was
 * applied and the measured velocity agreeing: the model slides (α -> 1), s
 * -> F(2) = f_m = 50 N, ż -> 0, ψ_F -> sgn(v) = 1 (∂s/∂f_m in steady
 * sliding), and u -> f_m + σ2 v = 50.8 N.  The predictor is exact (e_o = 0),
 * so no estimate moves. */
void test_steady_sliding_by_hand(void)
{
    epac_robust_out_f32_t out;
    float u = 0.0f;
    hold_speed(2.0f, 3000, &u, &out);
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, 50.0f, R.s_n);
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 0.5f, out.zhat_m);    /* z_ss = f_m/σ0 */
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 1.0f, out.alpha);
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, 50.8f, out.u_cmd_n);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 1.0f, R.psi_fc);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, out.e_o_m_per_s);
    for (int i = 0; i < EPAC_ROB_NPAR; i++) {
        TEST_ASSERT_FLOAT_WITHIN(TOL_PARAM * R.theta0[i], R.theta0[i], R.theta[i]);
    }
    TEST_ASSERT_TRUE(R.counters.adapt_steps > 2900u);
    TEST_ASSERT_TRUE(R.counters.s_clips == 0u);
}

/* Pre-sliding: from rest, v = 0.01 m/s for 1000 steps moves 0.01 m, far below
 * z_ba: s = σ0 x = 1 N exactly (trapezoid of a constant, compensated sum),
 * ψ_σ = ∂s/∂σ0 = x = 0.01 m, ψ_F = 0 (the level has not been reached). */
void test_presliding_sensitivities(void)
{
    epac_robust_out_f32_t out;
    float u = 0.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 0.01f, 0.01f, 0.0f, u, false, &out));
    u = out.u_cmd_n;
    hold_speed(0.01f, 1000, &u, &out);
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 1.0f, R.s_n);
    TEST_ASSERT_FLOAT_WITHIN(1e-8f, 0.01f, out.zhat_m);
    /* ψ_σ is a plain float sum (a sensitivity needs no compensated sum):
     * 1000 additions of 1e-5 to 0.01, each rounded by <= 4.7e-10 */
    TEST_ASSERT_FLOAT_WITHIN(5e-7f, 0.01f, R.psi_sigma0_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, R.psi_fc);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, out.alpha);
    /* u = s + (σ1 + σ2) v + dt/2 σ0 v = 1 + 0.104 + 0.0005 = 1.1045 N */
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 1.1045f, out.u_cmd_n);
}

/* The force of step 1 was clipped to 300 N (u_cmd was 530.4604): the
 * predictor uses the force applied, a = (300 - f̄1)/m̂ = (300 - 10.4604)/10
 * = 28.95396, v̂ = 1.02895396, e_o = 1.1 - v̂ = 0.07104604; the adaptation
 * is held and counted. */
void test_clipped_force_freezes_adaptation(void)
{
    epac_robust_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 1.0f, 1.5f, 2.0f, 0.0f, false, &out));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 1.1f, 1.5f, 2.0f, 300.0f, true, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 1.02895396f, out.vhat_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.07104604f, out.e_o_m_per_s);
    TEST_ASSERT_EQUAL_UINT32(1u, R.counters.frozen_clip);
    TEST_ASSERT_EQUAL_UINT32(0u, R.counters.adapt_steps);
    for (int i = 0; i < EPAC_ROB_NPAR; i++) {
        TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, R.theta0[i], R.theta[i]);
    }
}

/* |v| < v_on: no estimate moves, whatever e_o. */
void test_slow_motion_freezes_adaptation(void)
{
    epac_robust_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 0.005f, 0.0f, 5.0f, 0.0f, false, &out));
    for (int n = 0; n < 50; n++) {
        /* a velocity that the model does not predict: e_o != 0 */
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, (n % 2) ? 0.009f : -0.009f, 0.0f, 5.0f,
                                            out.u_cmd_n + 40.0f, false, &out));
    }
    TEST_ASSERT_TRUE(fabsf(out.e_o_m_per_s) > 1e-3f);
    TEST_ASSERT_EQUAL_UINT32(50u, R.counters.frozen_slow);
    TEST_ASSERT_EQUAL_UINT32(0u, R.counters.adapt_steps);
    for (int i = 0; i < EPAC_ROB_NPAR; i++) {
        TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, R.theta0[i], R.theta[i]);
    }
}

/* vel_avg = 1: y is the mean over the last period, v = y + dt/2 a.
 * Step 1 (no previous period) is step 1 above; step 2 with y = 1.1 and
 * a = a_cmd,1 = 52.52: v = 1.1 + 0.0005 * 52.52 = 1.12626, v̂ = 1.05252,
 * e_o = 0.07374; the bristle integrates the count: s = σ0 dt y = 0.11 N. */
void test_encoder_mean_velocity_by_hand(void)
{
    cfg.robust.vel_avg = 1.0f;
    epac_robust_init_f32(&R, &cfg);
    epac_robust_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 1.0f, 1.5f, 2.0f, 0.0f, false, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 535.660504f, out.u_cmd_n);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 1.1f, 1.5f, 2.0f, out.u_cmd_n, false, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 1.12626f, out.v_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 1.05252f, out.vhat_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.07374f, out.e_o_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.11f, R.s_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, -0.37374f, out.vtilde_m_per_s);
}

/* vel_avg = 1, the bristle predictor for α: s0 + σ̂0 dt (v̄ - q0 s0) / (1 +
 * σ̂0 dt q0) with q0 = |v̄| (α/F of the last sample), the measured mean speed,
 * not the last sample's α |v| / F at its extrapolated v.  A stiff bristle
 * (σ̂0 = 1e5 N/m: σ̂0 |v| dt / F = 2 at 1 m/s) slides steadily at 1 m/s;
 * then the force applied is 10 kN off the command for two periods
 * (a_last = 1000 m/s^2: v = y + 0.5 m/s): with the extrapolated speed the
 * prediction would fall to 3/4 of F and α near 0 (a sliding bristle read as
 * sticking); with the mean speed it stays at F, α = 1. */
void test_encoder_predictor_rate_is_the_mean_speed_by_hand(void)
{
    zero_gains();
    cfg.robust.vel_avg = 1.0f;
    cfg.model.sigma0_n_per_m = 1.0e5f;
    epac_robust_init_f32(&R, &cfg);
    epac_robust_out_f32_t out;
    float u = 0.0f;
    hold_speed(1.0f, 50, &u, &out);
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 1.0f, out.alpha);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 1.0f, 1.0f, 0.0f, u + 1.0e4f, false, &out));
    u = out.u_cmd_n;
    const double s0 = (double)R.s_n;
    const double aof0 = (double)R.aof_prev;
    const double q_ext = (double)R.q_prev;
    TEST_ASSERT_TRUE(q_ext > 1.2 * aof0);          /* the extrapolated speed is past 1.2 m/s */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 1.0f, 1.0f, 0.0f, u + 1.0e4f, false, &out));
    const double sd = 1.0e5 * 1.0e-3;
    const float s_pred = (float)(s0 + sd * (1.0 - aof0 * s0) / (1.0 + sd * aof0));
    const float s_ext = (float)(s0 + sd * (1.0 - q_ext * s0) / (1.0 + sd * q_ext));
    float gp = 0.0f;
    const float v = out.v_m_per_s;
    const float want = epac_robust_alpha_f32(&R, s_pred, v, 1.0f / 50.0f, &gp);
    const float other = epac_robust_alpha_f32(&R, s_ext, v, 1.0f / 50.0f, &gp);
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 1.0f, want);
    TEST_ASSERT_TRUE(other < 0.5f);
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, want, out.alpha);
}

/* a_ff = v̇_d + minmod(Δ1, Δ0)/2.  With every other term of u fixed (m̂, f̄
 * frozen by zero gains, v = v_d, pre-sliding), the change of u between two
 * set-point histories is m Δa_ff:
 *  v̇_d = 0, 1, 2 (a ramp, v̈_d dt = 1): a_ff = 2 + 1/2 = 2.5 at the third step;
 *  v̇_d = 0, 0, 2 (a corner): minmod(2, 0) = 0, a_ff = 2;
 *  v̇_d = 0, 2, 2 (after the corner): minmod(0, 2) = 0, a_ff = 2;
 *  v̇_d = 3, 2, 0 (slowing down): minmod(-2, -1) = -1, a_ff = -0.5;
 *  v̇_d = 0, 2, 1 (the change reverses): minmod(-1, 2) = 0, a_ff = 1;
 *  v̇_d = 0, 2, 3 (the newer change is the smaller): minmod(1, 2) = 1,
 *  a_ff = 3.5;
 *  v̇_d = 0, 0.5, 0.2 (a reversal of small changes): minmod(-0.3, 0.5) = 0,
 *  a_ff = 0.2. */
void test_feed_forward_hold_correction_and_minmod(void)
{
    zero_gains();
    static const float hist[7][3] = {{0.0f, 1.0f, 2.0f}, {0.0f, 0.0f, 2.0f},
                                     {0.0f, 2.0f, 2.0f}, {3.0f, 2.0f, 0.0f},
                                     {0.0f, 2.0f, 1.0f}, {0.0f, 2.0f, 3.0f},
                                     {0.0f, 0.5f, 0.2f}};
    static const float a_ff[7] = {2.5f, 2.0f, 2.0f, -0.5f, 1.0f, 3.5f, 0.2f};
    for (int c = 0; c < 7; c++) {
        float u_ref = 0.0f;
        for (int pass = 0; pass < 2; pass++) {
            epac_robust_init_f32(&R, &cfg);
            epac_robust_out_f32_t out;
            float u = 0.0f;
            for (int n = 0; n < 3; n++) {
                /* pass 0: v̇_d = 0 throughout (reference); pass 1: the history */
                const float vdd = (pass == 0) ? 0.0f : hist[c][n];
                TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 0.02f, 0.02f, vdd, u, false, &out));
                u = out.u_cmd_n;
            }
            if (pass == 0) {
                u_ref = u;
            } else {
                /* m = 10 kg times a_ff; f̄'s dt/2 σ2 a_cmd term adds 0.0002 a_ff */
                TEST_ASSERT_FLOAT_WITHIN(1e-4f, 10.0002f * a_ff[c], u - u_ref);
            }
        }
    }
}

/* Adversarial inputs (finite, but wild: velocities jumping by up to 4 km/s,
 * forces that have nothing to do with the commands, set-points of ±1e3,
 * long stretches of one sign): every parameter estimate stays in its box,
 * α in [0, 1], |s| <= f̂_m + f_M - f_m, ẑ consistent with s; a step may
 * report divergence only with non-finite states, which it never reaches
 * here. */
void test_projection_holds_under_adversarial_inputs(void)
{
    uint32_t x = 12345u;   /* xorshift32: deterministic */
    epac_robust_out_f32_t out;
    uint32_t hits_seen = 0u;
    for (int n = 0; n < 200000; n++) {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        const float r1 = (float)(x & 0xFFFFu) / 65535.0f - 0.5f;
        const float r2 = (float)((x >> 16) & 0xFFFFu) / 65535.0f - 0.5f;
        /* amplitude 2, 100 or 4000 m/s around a bias of -20 or +20 m/s */
        static const float amp[3] = {2.0f, 100.0f, 4000.0f};
        const float y = amp[(n / 500) % 3] * r1 + ((n / 3000) % 2 ? 20.0f : -20.0f);
        const float vd = 2000.0f * r2;
        const float vdd = 1.0e4f * r1 * r2;
        const float u_applied = 5.0e4f * r2;
        const bool clipped = (n % 97) == 0;
        const uint32_t s_clips_before = R.counters.s_clips;
        const epac_status_t st = step(&R, y, vd, vdd, u_applied, clipped, &out);
        TEST_ASSERT_EQUAL_INT(EPAC_OK, st);
        if (R.counters.s_clips != s_clips_before) {
            /* a clip lands on ±F_max and drops the compensated sum's remainder */
            TEST_ASSERT_EQUAL_UINT32(s_clips_before + 1u, R.counters.s_clips);
            TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, R.s_comp_n);
            TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, R.theta[EPAC_ROB_FC] + R.dfs_n, fabsf(R.s_n));
        }
        for (int i = 0; i < EPAC_ROB_NPAR; i++) {
            TEST_ASSERT_TRUE(R.theta[i] >= R.lo_bound[i] && R.theta[i] <= R.hi_bound[i]);
        }
        TEST_ASSERT_TRUE(out.alpha >= 0.0f && out.alpha <= 1.0f);
        const float f_max = R.theta[EPAC_ROB_FC] + R.dfs_n;
        TEST_ASSERT_TRUE(fabsf(R.s_n) <= f_max);
        TEST_ASSERT_FLOAT_WITHIN(1e-5f * f_max, R.s_n, out.zhat_m * R.theta[EPAC_ROB_SIGMA0]);
        TEST_ASSERT_TRUE(isfinite(out.u_cmd_n));
        hits_seen = R.counters.proj_hits;
    }
    /* the inputs did push estimates into their bounds, and |s| into F_max */
    TEST_ASSERT_TRUE(hits_seen > 1000u);
    TEST_ASSERT_TRUE(R.counters.s_clips > 0u);
    TEST_ASSERT_TRUE(R.counters.frozen_clip > 1000u);
}

/* The projection's compare (epac_robust_f32.c, project_step) reads floats
 * as signed 32-bit integers: inside the box exactly when
 * (uint32_t)(bits - lo_bits) <= span_bits, below it exactly when
 * bits < lo_bits.  For every box the validation allows, from the widest to
 * a degenerate one, and for every float near either bound, for -0, +0, negative values, the
 * largest finite float and infinity, both must agree with the float
 * compares lo <= t <= hi and t < lo. */
static void check_box_compare(const epac_robust_f32_t *S, int i, float t)
{
    int32_t bits;
    memcpy(&bits, &t, sizeof(bits));
    const bool inside = (uint32_t)bits - (uint32_t)S->box[i].lo_bits <= S->box[i].span_bits;
    TEST_ASSERT_EQUAL_INT(t >= S->lo_bound[i] && t <= S->hi_bound[i], inside);
    if (!inside) {
        TEST_ASSERT_EQUAL_INT(t < S->lo_bound[i], bits < S->box[i].lo_bits);
    }
}

void test_box_compare_is_the_float_compare(void)
{
    static const float boxes[][2] = {
        {0.5f, 2.0f}, {1.0f, 1.0f}, {0.999f, 1.001f}, {1.0e-6f, 1.0e6f},
        {0.1f, 1.0f}, {1.0f, 3.0f}, {0.9999999f, 1.0000001f},
    };
    static const float specials[] = {-0.0f, 0.0f, -1.0f, -3.0e38f, 1.0e-45f, 3.4028235e38f,
                                     INFINITY, -INFINITY};
    uint32_t inside_seen = 0u;
    for (size_t b = 0; b < sizeof(boxes) / sizeof(boxes[0]); b++) {
        cfg.robust.p_min = boxes[b][0];
        cfg.robust.p_max = boxes[b][1];
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_config_validate_f32(&cfg, NULL));
        epac_robust_init_f32(&R, &cfg);
        for (int i = 0; i < EPAC_ROB_NPAR; i++) {
            const float ends[2] = {R.lo_bound[i], R.hi_bound[i]};
            for (int e = 0; e < 2; e++) {
                float t = ends[e];
                for (int k = 0; k < 256; k++) {
                    t = nextafterf(t, -INFINITY);
                }
                for (int k = 0; k < 512; k++) {
                    check_box_compare(&R, i, t);
                    inside_seen += (t >= R.lo_bound[i] && t <= R.hi_bound[i]);
                    t = nextafterf(t, INFINITY);
                }
            }
            for (size_t k = 0; k < sizeof(specials) / sizeof(specials[0]); k++) {
                check_box_compare(&R, i, specials[k]);
            }
            check_box_compare(&R, i, R.theta0[i]);
        }
    }
    TEST_ASSERT_TRUE(inside_seen > 1000u);
}

/* G'(r) = d(α r)/dr = α + r dα/dr, with dα/dr = (π/2) cos(π (w - 1/2)) /
 * (1 - k_ba), against double precision over the blend (the polynomial for
 * cos is the part of G' that nothing else checks). */
void test_gprime_is_the_derivative_of_alpha_r(void)
{
    const double kba = 0.7169;
    const double pi = 3.14159265358979323846;   /* k_ba in float below, as the module has it */
    const float f_n = 50.0f;
    for (int k = 1; k < 100; k++) {
        /* r as the module sees it: |s| (1/F) in float */
        const float s_f = (float)(kba + (1.0 - kba) * (double)k / 100.0) * f_n;
        const float inv_f = 1.0f / f_n;
        const double r = (double)(s_f * inv_f);
        const double w = (r - (double)0.7169f) / (1.0 - (double)0.7169f);
        const double x = pi * (w - 0.5);
        const double alpha = 0.5 + 0.5 * sin(x);
        const double g_want = alpha + r * 0.5 * pi * cos(x) / (1.0 - (double)0.7169f);
        float gp = -1.0f;
        const float a = epac_robust_alpha_f32(&R, s_f, 1.0f, inv_f, &gp);
        TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, (float)alpha, a);
        TEST_ASSERT_FLOAT_WITHIN(5e-6f, (float)g_want, gp);
    }
}

/* The level F(v) = f_m + (f_M - f_m) exp(-(v/v_s)^2) of eq. (23) at low
 * speed: held at v = 2 v_s, the bristle force slides to F(2 v_s) = 50 + 150
 * e^-4 = 52.747 N (not f_m's 50), and ẑ to F/σ0.  A stiff bristle (σ0 =
 * 1e5 N/m, as real contacts have) so that z_ss = 0.5 mm is crossed in a
 * quarter of a second at 2 mm/s. */
/* |s| <= F_max = f̂_m + f_M - f_m (200 N here) after every step: a bristle
 * force beyond it (placed there) comes back to the bound on its own side,
 * counted, with the compensated sum's remainder dropped. */
void test_bristle_force_beyond_f_max_is_clipped_on_its_side(void)
{
    static const float s_out[2] = {-250.0f, 260.0f};
    for (int c = 0; c < 2; c++) {
        epac_robust_init_f32(&R, &cfg);
        epac_robust_out_f32_t out;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 0.0f, 0.0f, 0.0f, 0.0f, false, &out));
        R.s_n = s_out[c];
        R.s_comp_n = 1.0e-6f;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 0.0f, 0.0f, 0.0f, out.u_cmd_n, false, &out));
        TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, (s_out[c] > 0.0f) ? 200.0f : -200.0f, R.s_n);
        TEST_ASSERT_EQUAL_UINT32(1u, R.counters.s_clips);
        TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, R.s_comp_n);
    }
}

void test_adaptation_runs_at_exactly_v_on(void)
{
    epac_robust_out_f32_t out;
    const float v_on = cfg.robust.v_on_m_per_s;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, v_on, v_on, 0.0f, 0.0f, false, &out));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, v_on, v_on, 0.0f, out.u_cmd_n, false, &out));
    TEST_ASSERT_EQUAL_UINT32(1u, R.counters.adapt_steps);   /* |v| >= v_on */
    TEST_ASSERT_EQUAL_UINT32(0u, R.counters.frozen_slow);
}

void test_stribeck_level_at_low_speed(void)
{
    cfg.model.sigma0_n_per_m = 1.0e5f;
    zero_gains();   /* the level alone: no estimate moves */
    epac_robust_init_f32(&R, &cfg);
    epac_robust_out_f32_t out;
    float u = 0.0f;
    hold_speed(0.002f, 5000, &u, &out); /* 5 s: 10 mm, twenty z_ss */
    const float f_want = (float)(50.0 + 150.0 * exp(-4.0));
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, f_want, R.s_n);
    TEST_ASSERT_FLOAT_WITHIN(1e-8f, f_want / 1.0e5f, out.zhat_m);
}

/* One adaptation step with all five sensitivities nonzero, against the law
 * of epac_robust.h evaluated in double: φ = (a_last, ψ_σ(1-c), ..., v)
 * placed in the state, e_o from the step itself,
 *   N = Σ γ_i θ_i0² φ_i², g = dt e_o m̂ l_o² / (m̂ l_o² + N),
 *   θ_i <- θ_i - g γ_i θ_i0² φ_i. */
static void adaptation_setup(float a_last, const float phi[EPAC_ROB_NPAR])
{
    epac_robust_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 1.0f, 1.0f, 0.0f, 0.0f, false, &out));   /* primed */
    R.a_cmd_prev = a_last;        /* the force applied = the command: a_last = a_cmd */
    R.e_o_prev = 0.0f;
    R.vhat_m_per_s = 1.0f;
    for (int i = 1; i < EPAC_ROB_NPAR; i++) {
        R.phi_prev[i] = phi[i];
    }
}

static float adaptation_y(float a_last, float e_o)
{
    return 1.0f + 1.0e-3f * a_last + e_o;   /* v̂ = 1 + dt a_last, e_o = y - v̂ */
}

static void expected_theta(const float before[EPAC_ROB_NPAR], float a_last,
                           const float phi[EPAC_ROB_NPAR], float e_o, double want[EPAC_ROB_NPAR])
{
    double ph[EPAC_ROB_NPAR];
    double excite = 0.0;
    for (int i = 0; i < EPAC_ROB_NPAR; i++) {
        ph[i] = (i == EPAC_ROB_MASS) ? (double)a_last : (double)phi[i];
        excite += (double)R.gain[i] * ph[i] * ph[i];
    }
    const double m_lo2 = (double)before[EPAC_ROB_MASS] * 50.0 * 50.0;
    const double g = 1.0e-3 * (double)e_o * m_lo2 / (m_lo2 + excite);
    for (int i = 0; i < EPAC_ROB_NPAR; i++) {
        double t = (double)before[i] - g * (double)R.gain[i] * ph[i];
        t = (t < (double)R.lo_bound[i]) ? (double)R.lo_bound[i] : t;
        want[i] = (t > (double)R.hi_bound[i]) ? (double)R.hi_bound[i] : t;
    }
}

void test_adaptation_step_with_every_sensitivity(void)
{
    /* γθ0²φ²: 2*30² + 5000*0.5² + 2500*0.8² + 60*1.5² + 0.16*40² = 5041
     * against m̂ l_o² = 25000 (each term at least 0.5 % of the sum, so that
     * each shows in m̂'s step) */
    static const float phi[EPAC_ROB_NPAR] = {0.0f, 0.5f, 0.8f, 1.5f, 40.0f};
    const float a_last = 30.0f;
    static const float e_os[2] = {0.05f, -0.03f};
    for (int c = 0; c < 2; c++) {
        epac_robust_init_f32(&R, &cfg);
        adaptation_setup(a_last, phi);
        float before[EPAC_ROB_NPAR];
        memcpy(before, R.theta, sizeof(before));
        epac_robust_out_f32_t out;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, adaptation_y(a_last, e_os[c]), 1.0f, 0.0f,
                                            R.u_cmd_prev_n, false, &out));
        TEST_ASSERT_FLOAT_WITHIN(1e-6f, e_os[c], out.e_o_m_per_s);
        double want[EPAC_ROB_NPAR];
        expected_theta(before, a_last, phi, out.e_o_m_per_s, want);
        for (int i = 0; i < EPAC_ROB_NPAR; i++) {
            /* every estimate moved, by what the law says (float rounding:
             * a few ulps of θ, and 1e-5 of the step) */
            const double moved = want[i] - (double)before[i];
            TEST_ASSERT_TRUE(fabs(moved) > 4.0 * 1.2e-7 * (double)before[i]);
            const float tol = (float)(4.0 * 1.2e-7 * (double)before[i] + 1e-5 * fabs(moved));
            TEST_ASSERT_FLOAT_WITHIN(tol, (float)want[i], R.theta[i]);
        }
        TEST_ASSERT_EQUAL_UINT32(1u, R.counters.adapt_steps);
        TEST_ASSERT_EQUAL_UINT32(0u, R.counters.proj_hits);
    }
}

/* The exact clamp near a bound (project_step's slow path): an estimate on
 * its bound pushed outward stays on it and counts a hit; pushed inward it
 * leaves by the law's step and counts none; not pushed at all it stays,
 * bit for bit, and counts none.  σ2 moves alone (only its φ is nonzero and
 * a_last = 0). */
void test_projection_at_the_bounds(void)
{
    static const float phi[EPAC_ROB_NPAR] = {0.0f, 0.0f, 0.0f, 0.0f, 2.0f};
    static const struct {
        bool at_hi;
        float e_o;      /* > 0 moves σ̂2 down (φ > 0), < 0 up */
        bool hit;
    } cases[] = {
        {true, -0.05f, true}, {true, 0.05f, false}, {false, 0.05f, true},
        {false, -0.05f, false}, {true, 0.0f, false}, {false, 0.0f, false},
    };
    const int i2 = EPAC_ROB_SIGMA2;
    for (size_t c = 0; c < sizeof(cases) / sizeof(cases[0]); c++) {
        epac_robust_init_f32(&R, &cfg);
        adaptation_setup(0.0f, phi);
        const float bound = cases[c].at_hi ? R.hi_bound[i2] : R.lo_bound[i2];
        R.theta[i2] = bound;
        float before[EPAC_ROB_NPAR];
        memcpy(before, R.theta, sizeof(before));
        epac_robust_out_f32_t out;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, adaptation_y(0.0f, cases[c].e_o), 1.0f, 0.0f,
                                            R.u_cmd_prev_n, false, &out));
        TEST_ASSERT_EQUAL_UINT32(cases[c].hit ? 1u : 0u, R.counters.proj_hits);
        TEST_ASSERT_TRUE(R.theta[i2] >= R.lo_bound[i2] && R.theta[i2] <= R.hi_bound[i2]);
        if (cases[c].hit || cases[c].e_o == 0.0f) {
            TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, bound, R.theta[i2]);
        } else {
            double want[EPAC_ROB_NPAR];
            expected_theta(before, 0.0f, phi, out.e_o_m_per_s, want);
            TEST_ASSERT_TRUE(R.theta[i2] != bound);
            TEST_ASSERT_FLOAT_WITHIN(1e-7f, (float)want[i2], R.theta[i2]);
        }
        for (int i = 0; i < EPAC_ROB_NPAR; i++) {   /* the others did not move */
            if (i != i2) {
                TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, before[i], R.theta[i]);
            }
        }
    }
}

/* The step after a lost sample (unprimed, estimates and s kept), by hand
 * from its own outputs: ẑ = s/σ̂0, e_o = 0, and u = m̂ a_cmd + f̂ + dt/2
 * (σ̂0 ż + σ̂2 a_cmd) with a_ff = v̇_d (no change of v̇_d or ż counted across
 * the gap), ż = v - α |v| s / F, F = f̂_m at 1 m/s, and a_cmd = a_ff -
 * (k + (σ̂1 (1 - α |s| / F) + σ̂2) / m̂) ṽ (the axis's damping left to it). */
void test_unprimed_step_after_a_lost_sample_by_hand(void)
{
    epac_robust_out_f32_t out;
    float u = 0.0f;
    for (int n = 0; n < 700; n++) {   /* 0.84 m: sliding; v̇_d rising, its changes > 0 */
        const float t = 1.0e-3f * (float)n;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 2.0f * t + 0.5f, 2.0f * t + 0.5f, 20.0f * t, u, false,
                                            &out));
        u = out.u_cmd_n;
    }
    TEST_ASSERT_TRUE(R.s_n > 40.0f && R.dvd_prev > 0.0f);
    const float s = R.s_n;
    epac_robust_unprime_f32(&R);
    const float y = 1.0f;
    const float vd = 1.2f;
    const float vdd = 30.0f;     /* a change of v̇_d across the gap that minmod would take */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, y, vd, vdd, 123.0f, false, &out));
    const float *th = R.theta;
    TEST_ASSERT_FLOAT_WITHIN(1e-6f * fabsf(s / th[EPAC_ROB_SIGMA0]), s / th[EPAC_ROB_SIGMA0],
                             out.zhat_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, out.e_o_m_per_s);
    const double zdot = (double)y - (double)out.alpha * (double)y * (double)s / (double)th[EPAC_ROB_FC];
    const double dz_dv = 1.0 - (double)out.alpha * fabs((double)s) / (double)th[EPAC_ROB_FC];
    const double damp = (double)th[EPAC_ROB_SIGMA1] * dz_dv + (double)th[EPAC_ROB_SIGMA2];
    const double a_cmd = (double)vdd -
                         (100.0 + damp / (double)th[EPAC_ROB_MASS]) * ((double)y - (double)vd);
    const double f_hat = (double)s + (double)th[EPAC_ROB_SIGMA1] * zdot + (double)th[EPAC_ROB_SIGMA2] * (double)y;
    const double f_bar = f_hat + 0.5e-3 * ((double)th[EPAC_ROB_SIGMA0] * zdot +
                                           (double)th[EPAC_ROB_SIGMA2] * a_cmd);
    const double u_want = (double)th[EPAC_ROB_MASS] * a_cmd + f_bar;
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, (float)u_want, out.u_cmd_n);
}

/* One bristle step in sliding by hand: the L-stable step of epac_robust.h,
 * s1 = s0 + σ̂0 dt (v̄ - q̄ s0) g(x), g(x) = (1 + x/2) / (1 + x (1 + x/2)),
 * x = σ̂0 q̄ dt, q̄ = (q0 + q1)/2, with v̄ the mean velocity and
 * q1 = α1 |v| / F from the step's own α (F = f̂_m at 2 m/s). */
void test_bristle_step_in_sliding_by_hand(void)
{
    zero_gains();   /* estimates fixed at the model */
    epac_robust_init_f32(&R, &cfg);
    epac_robust_out_f32_t out;
    float u = 0.0f;
    hold_speed(1.0f, 450, &u, &out); /* 0.45 m at 1 m/s: into the blend */
    const double s0 = (double)R.s_n;
    const double q0 = (double)R.q_prev;
    TEST_ASSERT_TRUE(out.alpha > 0.2f && out.alpha < 1.0f);   /* inside the blend */
    /* the sensitivities kept for the next step (epac_robust.h): with
     * c = σ̂1 λ / σ̂0, s_σ0 = ψ_σ (1 - c), s_fm = ψ_F - c (ψ_F - r),
     * s_σ1 = ż, s_σ2 = v */
    const float *th = R.theta;
    const float c = th[EPAC_ROB_SIGMA1] * R.lam_prev / th[EPAC_ROB_SIGMA0];
    const float r = R.lam_r_prev / R.lam_prev;
    TEST_ASSERT_TRUE(c > 0.01f);
    TEST_ASSERT_FLOAT_WITHIN(1e-6f * fabsf(R.psi_sigma0_m), R.psi_sigma0_m * (1.0f - c),
                             R.phi_prev[EPAC_ROB_SIGMA0]);
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, R.psi_fc - c * (R.psi_fc - r), R.phi_prev[EPAC_ROB_FC]);
    /* ż = v - q s at this sample (v = 1) */
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 1.0f - R.q_prev * R.s_n, R.phi_prev[EPAC_ROB_SIGMA1]);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 1.0f, R.phi_prev[EPAC_ROB_SIGMA2]);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 2.0f, 2.0f, 0.0f, u, false, &out));
    /* α of the step: eqs. (6)-(7) at the implicit-Euler predictor's end
     * value s0 + σ̂0 dt (v̄ - q0 s0) / (1 + σ̂0 dt q0) */
    float gp = 0.0f;
    const float s_pred = (float)(s0 + 100.0 * 1.0e-3 * (1.5 - q0 * s0) / (1.0 + 100.0e-3 * q0));
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, epac_robust_alpha_f32(&R, s_pred, 2.0f, 1.0f / 50.0f, &gp),
                             out.alpha);
    const double q1 = (double)out.alpha * 2.0 / 50.0;
    const double qbar = 0.5 * (q0 + q1);
    const double x = 100.0 * qbar * 1.0e-3;
    const double g = (1.0 + 0.5 * x) / (1.0 + x * (1.0 + 0.5 * x));
    const double s1 = s0 + 100.0 * 1.0e-3 * (1.5 - qbar * s0) * g;
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, (float)s1, R.s_n);
    TEST_ASSERT_TRUE(fabs(s1 - s0) > 0.01);
}

/* A bristle far too stiff for the period (σ̂0 = 1e7 N/m: σ̂0 |v| dt / F =
 * 200 at 1 m/s, the bristle saturating in 1 % of the period): through a
 * reversal the bristle force lands on the new steady state -F within two
 * steps and stays there, never past it, never rings about it (the
 * trapezoidal rule's factor tends to -1 there, and an explicit predictor
 * would overshoot past 0 and flip α, leaving s at twice the friction), and
 * the command stays within f_M + the viscous and damping terms. */
void test_a_stiff_bristle_lands_on_its_steady_state(void)
{
    zero_gains();
    cfg.model.sigma0_n_per_m = 1.0e7f;
    epac_robust_init_f32(&R, &cfg);
    epac_robust_out_f32_t out;
    float u = 0.0f;
    const float f_max = R.theta[EPAC_ROB_FC] + R.dfs_n;
    for (int n = 0; n < 400; n++) {
        const float v = (n < 200) ? 1.0f : -1.0f;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, v, v, 0.0f, u, false, &out));
        u = out.u_cmd_n;
        TEST_ASSERT_TRUE(fabsf(R.s_n) <= f_max);
        /* F at |v| = 1 m/s is f_m (the Stribeck bump is e^-1e6) */
        const float f_ss = (v > 0.0f) ? 50.0f : -50.0f;
        const int since = (n < 200) ? n : n - 200;
        if (since >= 2) {
            TEST_ASSERT_FLOAT_WITHIN(0.01f * 50.0f, f_ss, R.s_n);
        }
        /* u = m a_cmd + the period's mean friction, a_cmd = -k ṽ = 0 here:
         * within f_max + σ2 |v| + σ1 (|ż| + |Δż|/2), |ż| <= 2 |v| */
        const float visc = R.theta[EPAC_ROB_SIGMA2] * 1.0f;
        const float damp = R.theta[EPAC_ROB_SIGMA1] * 4.0f;
        TEST_ASSERT_TRUE(fabsf(u) <= f_max + visc + damp + 1.0f);
    }
}

/* reset is init without the coefficients: the same inputs after a reset
 * give the trace of a freshly initialised instance, bit for bit (a state
 * that reset forgot, such as the compensated sum's remainder, shows). */
void test_reset_equals_a_fresh_instance(void)
{
    epac_robust_out_f32_t out;
    float u = 0.0f;
    for (int n = 0; n < 700; n++) {
        const float t = 1.0e-3f * (float)n;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 0.03f * sinf(3.0f * t) + 0.001f, 0.03f * sinf(3.0f * t),
                                            0.09f * cosf(3.0f * t), u + 5.0f, (n % 50) == 0, &out));
        u = out.u_cmd_n;
    }
    TEST_ASSERT_TRUE(R.s_comp_n != 0.0f);
    epac_robust_reset_f32(&R);
    epac_robust_f32_t fresh;
    epac_robust_init_f32(&fresh, &cfg);
    float u_r = 0.0f;
    float u_f = 0.0f;
    for (int n = 0; n < 400; n++) {
        const float t = 1.0e-3f * (float)n;
        const float y = 0.02f * sinf(5.0f * t);
        epac_robust_out_f32_t o_r;
        epac_robust_out_f32_t o_f;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, y, y, 0.1f * cosf(5.0f * t), u_r, false, &o_r));
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&fresh, y, y, 0.1f * cosf(5.0f * t), u_f, false, &o_f));
        TEST_ASSERT_EQUAL_MEMORY(&o_f, &o_r, sizeof(o_f));
        u_r = o_r.u_cmd_n;
        u_f = o_f.u_cmd_n;
    }
    TEST_ASSERT_EQUAL_MEMORY(fresh.theta, R.theta, sizeof(R.theta));
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, fresh.s_n, R.s_n);
}

/* With all gains 0 the estimates stay exactly at the model, whatever e_o. */
void test_zero_gains_keep_the_model(void)
{
    zero_gains();
    epac_robust_init_f32(&R, &cfg);
    epac_robust_out_f32_t out;
    for (int n = 0; n < 2000; n++) {
        const float t = 1.0e-3f * (float)n;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 5.0f * sinf(7.0f * t), 5.0f * sinf(7.0f * t + 0.1f),
                                            35.0f * cosf(7.0f * t), 300.0f * cosf(3.0f * t), false, &out));
    }
    TEST_ASSERT_TRUE(R.counters.adapt_steps > 1000u);
    for (int i = 0; i < EPAC_ROB_NPAR; i++) {
        TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, R.theta0[i], R.theta[i]);
    }
}

/* reset: the rest state and the model again, counters kept; unprime: the
 * estimates kept, the next step integrates nothing (s unchanged) and
 * predicts nothing (e_o = 0). */
void test_reset_and_unprime(void)
{
    epac_robust_out_f32_t out;
    float u = 0.0f;
    for (int n = 0; n < 500; n++) {
        const float t = 1.0e-3f * (float)n;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 3.0f * sinf(10.0f * t) + 0.2f, 3.0f * sinf(10.0f * t),
                                            30.0f * cosf(10.0f * t), u + 25.0f, false, &out));
        u = out.u_cmd_n;
    }
    TEST_ASSERT_TRUE(fabsf(R.s_n) > 1.0f);
    TEST_ASSERT_TRUE(fabsf(R.theta[EPAC_ROB_MASS] - 10.0f) > 1e-3f);
    const uint32_t adapted = R.counters.adapt_steps;

    /* unprime */
    const float s_before = R.s_n;
    float theta_before[EPAC_ROB_NPAR];
    memcpy(theta_before, R.theta, sizeof(theta_before));
    epac_robust_unprime_f32(&R);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 1.0f, 1.0f, 0.0f, 999.0f, false, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, s_before, R.s_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, out.e_o_m_per_s);
    TEST_ASSERT_EQUAL_MEMORY(theta_before, R.theta, sizeof(theta_before));
    TEST_ASSERT_EQUAL_UINT32(adapted, R.counters.adapt_steps);

    /* reset */
    epac_robust_reset_f32(&R);
    TEST_ASSERT_FALSE(R.primed);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, R.s_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, R.psi_sigma0_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, R.psi_fc);
    TEST_ASSERT_EQUAL_MEMORY(R.theta0, R.theta, sizeof(R.theta));
    TEST_ASSERT_EQUAL_UINT32(adapted, R.counters.adapt_steps);
    /* after reset the first step is the first step by hand again */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 1.0f, 1.5f, 2.0f, 0.0f, false, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 535.660504f, out.u_cmd_n);
}

/* A closed-loop-like sequence: a plant of 12 kg with the model's friction
 * replaced by 60 N Coulomb + 12 N s/m (not the model), integrated in the
 * test by explicit Euler so every estimate moves. */
static void seq_step(epac_robust_f32_t *S, int n, float *v, float *u, epac_robust_out_f32_t *out)
{
    const float t = 1.0e-3f * (float)n;
    const float vd = 4.0f * sinf(8.0f * t);
    const float vdd = 32.0f * cosf(8.0f * t);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(S, *v, vd, vdd, *u, false, out));
    *u = out->u_cmd_n;
    const float fr = ((*v > 0.0f) ? 60.0f : ((*v < 0.0f) ? -60.0f : 0.0f)) + 12.0f * *v;
    *v += 1.0e-3f * (*u - fr) / 12.0f;
}

void test_two_halves_equal_one_run(void)
{
    enum { N = 3000 };
    epac_robust_f32_t one;
    epac_robust_init_f32(&one, &cfg);
    epac_robust_out_f32_t out_one;
    float v1 = 0.0f;
    float u1 = 0.0f;
    for (int n = 0; n < N; n++) {
        seq_step(&one, n, &v1, &u1, &out_one);
    }
    /* the fixture in two halves, an unrelated instance stepped in between */
    epac_robust_out_f32_t out_two;
    float v2 = 0.0f;
    float u2 = 0.0f;
    for (int n = 0; n < N / 2; n++) {
        seq_step(&R, n, &v2, &u2, &out_two);
    }
    epac_robust_f32_t other;
    epac_robust_init_f32(&other, &cfg);
    epac_robust_out_f32_t out_other;
    float vo = 0.5f;
    float uo = 100.0f;
    for (int n = 0; n < 333; n++) {
        seq_step(&other, 7 * n, &vo, &uo, &out_other);
    }
    for (int n = N / 2; n < N; n++) {
        seq_step(&R, n, &v2, &u2, &out_two);
    }
    /* a non-trivial state: the estimates moved */
    TEST_ASSERT_TRUE(fabsf(one.theta[EPAC_ROB_MASS] - 10.0f) > 0.1f);
    TEST_ASSERT_TRUE(fabsf(one.theta[EPAC_ROB_FC] - 50.0f) > 0.1f);
    TEST_ASSERT_TRUE(fabsf(one.s_n) > 1.0f);
    TEST_ASSERT_EQUAL_MEMORY(&one, &R, sizeof(R));
    TEST_ASSERT_EQUAL_MEMORY(&out_one, &out_two, sizeof(out_one));
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, v1, v2);
}

#define ROBUST_C "firmware/src/epac_robust_f32.c"

/* Programmer bugs trip EPAC_ASSERT: a NULL instance, config, input or
 * output, and a model that validation would have refused (init divides by
 * m and v_s and by 1 - k_ba). */
void test_programmer_bugs_assert(void)
{
    const epac_robust_in_f32_t in = {.y_m_per_s = 0.0f, .vd_m_per_s = 0.0f,
                                     .vd_dot_m_per_s2 = 0.0f, .dt_s = 1.0e-3f,
                                     .u_applied_n = 0.0f, .clipped = false};
    epac_robust_out_f32_t out;
    EXPECT_EPAC_ASSERT(ROBUST_C, epac_robust_init_f32(NULL, &cfg));
    EXPECT_EPAC_ASSERT(ROBUST_C, epac_robust_init_f32(&R, NULL));
    EXPECT_EPAC_ASSERT(ROBUST_C, epac_robust_reset_f32(NULL));
    EXPECT_EPAC_ASSERT(ROBUST_C, epac_robust_unprime_f32(NULL));
    EXPECT_EPAC_ASSERT(ROBUST_C, (void)epac_robust_step_f32(NULL, &in, &out));
    EXPECT_EPAC_ASSERT(ROBUST_C, (void)epac_robust_step_f32(&R, NULL, &out));
    EXPECT_EPAC_ASSERT(ROBUST_C, (void)epac_robust_step_f32(&R, &in, NULL));
    float gp = 0.0f;
    EXPECT_EPAC_ASSERT(ROBUST_C, (void)epac_robust_alpha_f32(NULL, 1.0f, 1.0f, 0.02f, &gp));
    EXPECT_EPAC_ASSERT(ROBUST_C, (void)epac_robust_alpha_f32(&R, 1.0f, 1.0f, 0.02f, NULL));
    epac_config_f32_t bad = cfg;
    bad.model.mass_kg = 0.0f;
    EXPECT_EPAC_ASSERT(ROBUST_C, epac_robust_init_f32(&R, &bad));
    bad = cfg;
    bad.model.k_ba = 1.0f;
    EXPECT_EPAC_ASSERT(ROBUST_C, epac_robust_init_f32(&R, &bad));
    bad.model.k_ba = 1.5f;
    EXPECT_EPAC_ASSERT(ROBUST_C, epac_robust_init_f32(&R, &bad));
    bad = cfg;
    bad.model.mass_kg = -1.0f;
    EXPECT_EPAC_ASSERT(ROBUST_C, epac_robust_init_f32(&R, &bad));
    bad = cfg;
    bad.model.vs_m_per_s = 0.0f;
    EXPECT_EPAC_ASSERT(ROBUST_C, epac_robust_init_f32(&R, &bad));
    bad.model.vs_m_per_s = -1.0e-3f;
    EXPECT_EPAC_ASSERT(ROBUST_C, epac_robust_init_f32(&R, &bad));
    /* small but valid: no assertion */
    bad = cfg;
    bad.model.mass_kg = 0.05f;
    bad.model.vs_m_per_s = 1.0e-5f;
    epac_robust_init_f32(&R, &bad);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.05f, R.theta0[EPAC_ROB_MASS]);
    /* and a valid call does not assert: the harness tells the two apart */
    epac_robust_init_f32(&R, &cfg);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_robust_step_f32(&R, &in, &out));
}

/* The model monitor and the scheduled integral (epac_robust.h, "Integral
 * action scheduled by the model monitor").  A "plant" that never moves:
 * y stays at 0.5 m/s while the force applied is the command plus 20 N the
 * model does not know of, so the predictor expects 2 m/s^2 that never
 * comes and e_o is a growing bias.  Adaptation off (zero_gains) so that
 * only the monitor and J act.  w rises at w_up = 2 1/s: after n steps
 * with evidence, w = n dt w_up exactly until it meets 1. */
static int bias_run(epac_robust_f32_t *S, int n_steps, bool clipped, int *first_bad)
{
    epac_robust_out_f32_t out;
    float u = 0.0f;
    int evidence_steps = 0;
    *first_bad = -1;
    for (int n = 0; n < n_steps; n++) {
        const float w_before = S->w_int;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(S, 0.5f, 0.51f, 0.0f, u + 20.0f, clipped, &out));
        u = out.u_cmd_n;
        if (S->w_int > w_before) {
            evidence_steps++;
        }
        TEST_ASSERT_TRUE(S->w_int >= 0.0f && S->w_int <= 1.0f);
        /* the flag is w >= 1/2 with the force error above 5 % of f_m */
        TEST_ASSERT_TRUE((S->w_int >= 0.5f && fabsf(S->eo_lp) > S->bad_eo_m_per_s) ==
                         epac_robust_model_bad_f32(S));
        if (*first_bad < 0 && epac_robust_model_bad_f32(S)) {
            *first_bad = n;
        }
    }
    return evidence_steps;
}

void test_monitor_and_integral_follow_a_bias(void)
{
    zero_gains();
    cfg.gains.ki_per_s2 = 8.0e4f;
    epac_robust_init_f32(&R, &cfg);
    /* the flag's threshold: 0.05 f_m / (m l_o) = 0.05 * 50 / (10 * 50) */
    TEST_ASSERT_FLOAT_WITHIN(1e-9f, 5.0e-3f, R.bad_eo_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(1e-7f, 0.05f, R.ev_c);
    int first_bad;
    const int ev = bias_run(&R, 400, false, &first_bad);
    /* evidence from (almost) the start, once |ē| passes the floor (measured:
     * 383 of 400 steps); w = 1/2 takes 250 steps of it, and the flag also
     * waits for |ē| > 5 mm/s (measured: from step 266) */
    TEST_ASSERT_TRUE(ev >= 375);
    TEST_ASSERT_TRUE(first_bad >= 249 && first_bad <= 280);
    TEST_ASSERT_FLOAT_WITHIN(2e-5f, (float)ev * 2.0e-3f, R.w_int);
    /* ṽ = -0.01 < 0: J falls (the law adds -J) until |m0 J| meets the
     * force limit, 500 N / 10 kg */
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, -50.0f, R.j_m_per_s2);
    /* the same run without the integral's gain: the monitor alike, J = 0 */
    epac_robust_f32_t R0;
    cfg.gains.ki_per_s2 = 0.0f;
    epac_robust_init_f32(&R0, &cfg);
    int first_bad0;
    TEST_ASSERT_EQUAL_INT(ev, bias_run(&R0, 400, false, &first_bad0));
    TEST_ASSERT_EQUAL_INT(first_bad, first_bad0);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, R0.j_m_per_s2);
    /* reset clears the monitor and J */
    epac_robust_reset_f32(&R);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, R.j_m_per_s2);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, R.w_int);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, R.eo_lp);
    TEST_ASSERT_FALSE(epac_robust_model_bad_f32(&R));
}

/* An error of zero mean (a measured velocity that alternates by 1 mm/s
 * about the set-point, a sensor's noise at its worst frequency): ē stays
 * small against the RMS and the integral never engages. */
void test_monitor_ignores_a_zero_mean_error(void)
{
    zero_gains();
    cfg.gains.ki_per_s2 = 8.0e4f;
    epac_robust_init_f32(&R, &cfg);
    epac_robust_out_f32_t out;
    float u = 0.0f;
    for (int n = 0; n < 2000; n++) {
        const float y = 0.5f + (((n & 1) != 0) ? 1.0e-3f : -1.0e-3f);
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, y, 0.5f, 0.0f, u, false, &out));
        u = out.u_cmd_n;
        TEST_ASSERT_FALSE(epac_robust_model_bad_f32(&R));
        TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, R.j_m_per_s2);
    }
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, R.w_int);
    TEST_ASSERT_TRUE(R.eo_lp * R.eo_lp < EPAC_ROB_EV_RATIO * R.eo2_lp);
}

/* J is held while the force was clipped (anti-windup), and without
 * evidence it leaks away: w falls at 1 1/s, then J decays at λ_J = 5 1/s. */
void test_integral_held_while_clipped_and_leaks_without_evidence(void)
{
    zero_gains();
    cfg.gains.ki_per_s2 = 8.0e4f;
    epac_robust_init_f32(&R, &cfg);
    int first_bad;
    (void)bias_run(&R, 600, false, &first_bad);
    const float j_built = R.j_m_per_s2;
    TEST_ASSERT_TRUE(j_built < 0.0f);
    (void)bias_run(&R, 50, true, &first_bad);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, j_built, R.j_m_per_s2);
    /* a plant that is the model: y is exactly the predictor's v̂ (the
     * force applied is the command, so â is the commanded acceleration),
     * e_o = 0, no evidence; after 3 s w is 0 and J has leaked */
    epac_robust_out_f32_t out;
    float u = R.u_cmd_prev_n;
    for (int n = 0; n < 3000; n++) {
        const float y = R.vhat_m_per_s + 1.0e-3f * (R.a_cmd_prev + R.lo_per_s * R.e_o_prev);
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, y, 0.5f, 0.0f, u, false, &out));
        TEST_ASSERT_FLOAT_WITHIN(1e-6f, 0.0f, out.e_o_m_per_s);
        u = out.u_cmd_n;
    }
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, R.w_int);
    TEST_ASSERT_TRUE(fabsf(R.j_m_per_s2) < 0.01f * fabsf(j_built));
    TEST_ASSERT_FALSE(epac_robust_model_bad_f32(&R));
}

/* The monitor's and the integral's coefficients at init, and one step of
 * the w = 0 path by hand:
 *  - the filter's dt / τ_e caps at 1 (dt = 25 ms against τ_e = 20 ms);
 *  - |J| <= force_max / m0: 0.5 N / 10 kg = 0.05; no force limit gives
 *    3e38, the float range's own bound;
 *  - with w = 0 and no evidence (e_o = 0, ē = 0), J leaks by dt λ_J:
 *    J = 2 - 1e-3 * 5 * 2 = 1.99; a clipped force holds it at 2. */
void test_integral_coefficients_and_the_leak_by_hand(void)
{
    epac_config_f32_t c25 = cfg;
    c25.dt_s = 0.025f;                    /* dt / τ_e = 1.25 */
    c25.gains.k_per_s = 20.0f;            /* k dt <= 1 */
    c25.robust.lo_per_s = 20.0f;          /* l_o dt <= 1 */
    c25.gains.ki_per_s2 = 1000.0f;        /* k_i dt^2 < 4 - 2 k dt */
    epac_param_id_t bad = EPAC_PARAM_NONE;
    TEST_ASSERT_EQUAL_INT_MESSAGE(EPAC_OK, epac_config_validate_f32(&c25, &bad),
                                  epac_param_info(bad) ? epac_param_info(bad)->name : "?");
    epac_robust_init_f32(&R, &c25);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 1.0f, R.ev_c);
    cfg.force_max_n = 0.5f;
    epac_robust_init_f32(&R, &cfg);
    TEST_ASSERT_FLOAT_WITHIN(1e-9f, 0.05f, R.j_max_m_per_s2);
    cfg.force_max_n = 0.0f;
    epac_robust_init_f32(&R, &cfg);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 3.0e38f, R.j_max_m_per_s2);

    zero_gains();
    cfg.force_max_n = 500.0f;
    for (int clipped = 0; clipped < 2; clipped++) {
        epac_robust_init_f32(&R, &cfg);
        epac_robust_out_f32_t out;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, 0.5f, 0.5f, 0.0f, 0.0f, false, &out));
        R.w_int = 0.0f;
        R.j_m_per_s2 = 2.0f;
        R.eo_lp = 0.0f;
        R.eo2_lp = 0.0f;
        /* y exactly the predictor's next v̂ (the force applied the command):
         * e_o = 0 */
        const float y = R.vhat_m_per_s + 1.0e-3f * (R.a_cmd_prev + R.lo_per_s * R.e_o_prev);
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&R, y, 0.5f, 0.0f, R.u_cmd_prev_n, clipped != 0,
                                            &out));
        TEST_ASSERT_FLOAT_WITHIN(1e-7f, 0.0f, out.e_o_m_per_s);
        TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, R.w_int);
        TEST_ASSERT_FLOAT_WITHIN(1e-6f, clipped ? 2.0f : 1.99f, R.j_m_per_s2);
    }
}

/* The axis's own damping is left to it (epac_robust.h, "Control"): at rest
 * in pre-sliding, a velocity error that stays changes the force by -m̂ k ṽ,
 * whatever σ̂1 and σ̂2.  With σ̂1 = 5000 N s/m against m̂ k = 1000 N s/m the
 * model's friction at the measured v holds +(σ̂1 + σ̂2) ṽ of it; cancelled,
 * it would leave net +4000 N s/m (the control's velocity feedback
 * positive, the axis's damping all that holds it).  Two instances, one told y = 0 and one y = 1e-4 m/s for three
 * samples after ten at rest, v_d = 0: the forces differ by -m̂ k 1e-4 up to
 * the bristle force of the offset (σ0 dt per sample, 0.25 N s/m here) and
 * dt/2 σ̂2 a_cmd (1e-4 of m̂ k). */
void test_the_axis_keeps_its_own_damping(void)
{
    zero_gains();
    cfg.model.sigma1_ns_per_m = 5000.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_config_validate_f32(&cfg, NULL));
    static epac_robust_f32_t A, B;
    epac_robust_init_f32(&A, &cfg);
    epac_robust_init_f32(&B, &cfg);
    epac_robust_out_f32_t oa, ob;
    float ua = 0.0f;
    float ub = 0.0f;
    for (int n = 0; n < 10; n++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&A, 0.0f, 0.0f, 0.0f, ua, false, &oa));
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&B, 0.0f, 0.0f, 0.0f, ub, false, &ob));
        ua = oa.u_cmd_n;
        ub = ob.u_cmd_n;
    }
    const float dy = 1.0e-4f;
    for (int n = 0; n < 3; n++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&A, 0.0f, 0.0f, 0.0f, ua, false, &oa));
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(&B, dy, 0.0f, 0.0f, ub, false, &ob));
        ua = oa.u_cmd_n;
        ub = ob.u_cmd_n;
    }
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, ob.alpha);     /* pre-sliding */
    const float mk = B.theta[EPAC_ROB_MASS] * B.k_per_s;
    const float gain = (ub - ua) / dy;
    printf("  force per velocity error, sigma1 5000 N s/m: %.1f N s/m (-m k = %.1f)\n",
           (double)gain, (double)-mk);
    TEST_ASSERT_FLOAT_WITHIN(0.01f * mk, -mk, gain);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_init_coefficients);
    RUN_TEST(test_alpha_matches_the_friction_module);
    RUN_TEST(test_alpha_by_hand);
    RUN_TEST(test_first_step_by_hand);
    RUN_TEST(test_second_step_by_hand);
    RUN_TEST(test_steady_sliding_by_hand);
    RUN_TEST(test_presliding_sensitivities);
    RUN_TEST(test_clipped_force_freezes_adaptation);
    RUN_TEST(test_slow_motion_freezes_adaptation);
    RUN_TEST(test_encoder_mean_velocity_by_hand);
    RUN_TEST(test_encoder_predictor_rate_is_the_mean_speed_by_hand);
    RUN_TEST(test_feed_forward_hold_correction_and_minmod);
    RUN_TEST(test_projection_holds_under_adversarial_inputs);
    RUN_TEST(test_zero_gains_keep_the_model);
    RUN_TEST(test_box_compare_is_the_float_compare);
    RUN_TEST(test_gprime_is_the_derivative_of_alpha_r);
    RUN_TEST(test_stribeck_level_at_low_speed);
    RUN_TEST(test_adaptation_runs_at_exactly_v_on);
    RUN_TEST(test_bristle_force_beyond_f_max_is_clipped_on_its_side);
    RUN_TEST(test_adaptation_step_with_every_sensitivity);
    RUN_TEST(test_projection_at_the_bounds);
    RUN_TEST(test_unprimed_step_after_a_lost_sample_by_hand);
    RUN_TEST(test_reset_equals_a_fresh_instance);
    RUN_TEST(test_bristle_step_in_sliding_by_hand);
    RUN_TEST(test_a_stiff_bristle_lands_on_its_steady_state);
    RUN_TEST(test_reset_and_unprime);
    RUN_TEST(test_two_halves_equal_one_run);
    RUN_TEST(test_programmer_bugs_assert);
    RUN_TEST(test_monitor_and_integral_follow_a_bias);
    RUN_TEST(test_monitor_ignores_a_zero_mean_error);
    RUN_TEST(test_integral_held_while_clipped_and_leaks_without_evidence);
    RUN_TEST(test_integral_coefficients_and_the_leak_by_hand);
    RUN_TEST(test_the_axis_keeps_its_own_damping);
    return UNITY_END();
}
