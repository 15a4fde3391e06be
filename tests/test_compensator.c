/*
 * test_compensator.c - the compensator step (eqs. 14, 16, 17 tied together):
 * first-step values by hand, the modes, input validation and the safe
 * output, the force limit and its anti-windup invariant, divergence, reset
 * and skip, determinism; the robust mode through the same step (dispatch,
 * limit and anti-windup hold, bad input, divergence, skip).
 */
#include <math.h>
#include <string.h>
#include "unity.h"
#include "expect_assert.h"

#define TOL_EXACT 0.0f   /* a value stored or clipped to, not computed */
#include "epac/epac_compensator.h"

#define TOL_FORCE_N 1.0e-3f
#define TOL_STATE 1.0e-6f

void test_bad_config_names_field_and_outputs_zero(void);
void test_first_step_adaptive_by_hand(void);
void test_first_step_modes_by_hand(void);
void test_second_step_integrates(void);
void test_input_rejected_gives_zero_force(void);
void test_dt_limits(void);
void test_force_limit_clips_and_counts(void);
void test_anti_windup_never_pushes_into_the_limit(void);
void test_divergence_resets_and_outputs_zero(void);
void test_reset_restores_alpha_hat0(void);
void test_skip_keeps_estimates(void);
void test_deterministic(void);
void test_force_exactly_at_the_limit_is_not_saturated(void);
void test_robust_force_exactly_at_the_limit_is_not_saturated(void);
void test_anti_windup_only_where_alpha_hat_is_in_the_law(void);
void test_robust_first_step_by_hand(void);
void test_robust_limit_holds_adaptation_predictor_uses_applied_force(void);
void test_robust_input_rejected_and_divergence_give_zero_force(void);
void test_robust_skip_keeps_estimates(void);
void test_programmer_bugs_assert(void);
void test_refused_sample_outputs_zero_and_restarts(void);
void test_init_and_reset_start_from_alpha_hat0(void);
void test_storage_never_initialised_is_refused(void);
void test_non_finite_alpha_hat_is_diverged(void);
void test_observer_divergence_resets(void);
void test_absurd_feedforward_is_diverged_not_inf(void);
void test_tiny_force_limit_applies(void);
void test_negative_limit_exactly_and_beyond(void);
void test_pi_mode_through_the_compensator(void);
void test_pi_absurd_feedforward_is_diverged(void);
void test_pi_first_step_after_reset_is_not_clipped(void);
void test_read_only_outputs_and_estimates(void);
void test_force_mode_step_is_the_set_point_within_the_limit(void);

static epac_config_f32_t cfg;
static epac_compensator_f32_t comp;

void setUp(void)
{
    epac_config_default_f32(&cfg);
    cfg.force_max_n = 0.0f;     /* the paper's idealised actuator ... */
    cfg.v_max_m_per_s = 0.0f;   /* ... and no velocity limit */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
}

void tearDown(void)
{
}

static epac_status_t step(float v, float vd, float vd_dot, float dt, epac_comp_out_f32_t *out)
{
    const epac_comp_in_f32_t in = {v, vd, vd_dot, dt};
    return epac_compensator_step_f32(&comp, &in, out);
}

void test_bad_config_names_field_and_outputs_zero(void)
{
    epac_param_id_t bad = EPAC_PARAM_NONE;
    cfg.model.sigma1_ns_per_m = -1.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_POSITIVE, epac_compensator_init_f32(&comp, &cfg, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_SIGMA1, bad);
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE, step(1.0f, 0.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 0.0f, out.u_n);
}

/* First step: x̂ = 0, α̂ = 0, so eq. (16) reduces to
 * u = m (v̇_d - k (v - v_d)) + (σ1+σ2) v
 *   = 10 (2 - 100 (1 - 1.5)) + 10.4 * 1 = 10 * 52 + 10.4 = 530.4 N. */
void test_first_step_adaptive_by_hand(void)
{
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 1.5f, 2.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 530.4f, out.u_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 530.4f, out.u_cmd_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, out.vhat_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, out.zhat_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, out.alpha_hat);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 1.0f, out.e_o_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, -0.5f, out.vtilde_m_per_s);
    TEST_ASSERT_FALSE(out.saturated);
    TEST_ASSERT_EQUAL_UINT32(1u, comp.counters.steps);
}

/* viscous: same as above (ẑ = 0 makes the two agree) ... so use none:
 * u = 10 (2 - 100 (1 - 1.5)) = 520 N; viscous adds 10.4 N. */
void test_first_step_modes_by_hand(void)
{
    epac_comp_out_f32_t out;
    cfg.mode = EPAC_MODE_NONE;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 1.5f, 2.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 520.0f, out.u_n);
    cfg.mode = EPAC_MODE_VISCOUS;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 1.5f, 2.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 530.4f, out.u_n);
}

/* Second step: the observer integrates one period with the force of step 1
 * and ẑ becomes non-zero; the mode then changes u by σ0 ẑ - σ1 α̂ ẑ ρ
 * (α̂ is still 0 after one step since ẑ was 0: eq. (17) rate is 0). */
void test_second_step_integrates(void)
{
    epac_comp_out_f32_t out1;
    epac_comp_out_f32_t out2;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 1.0f, 0.0f, 1e-3f, &out1));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 1.0f, 0.0f, 1e-3f, &out2));
    TEST_ASSERT_TRUE(fabsf(out2.zhat_m) > 1.0e-4f);   /* v = 1 moved ẑ */
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, out2.alpha_hat);
    /* u = 0 + 10.4 v + σ0 ẑ (α̂ = 0) */
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 10.4f + 100.0f * out2.zhat_m, out2.u_n);
}

void test_input_rejected_gives_zero_force(void)
{
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 0.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_TRUE(fabsf(out.u_n) > 1.0f);
    const float bad[] = {NAN, INFINITY, -INFINITY};
    for (unsigned i = 0; i < 3u; i++) {
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, step(bad[i], 0.0f, 0.0f, 1e-3f, &out));
        TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 0.0f, out.u_n);
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, step(0.0f, bad[i], 0.0f, 1e-3f, &out));
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, step(0.0f, 0.0f, bad[i], 1e-3f, &out));
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, step(0.0f, 0.0f, 0.0f, bad[i], &out));
    }
    TEST_ASSERT_EQUAL_UINT32(12u, comp.counters.input_rejects);
    TEST_ASSERT_EQUAL_UINT32(1u, comp.counters.steps);
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 0.0f, comp.out.u_n);
    /* a good sample afterwards works again */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 0.0f, 0.0f, 1e-3f, &out));
}

/* dt must lie in (0, 2 dt_nominal]. */
void test_dt_limits(void)
{
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, step(0.0f, 0.0f, 0.0f, 0.0f, &out));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, step(0.0f, 0.0f, 0.0f, -1e-3f, &out));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, step(0.0f, 0.0f, 0.0f, 2.1e-3f, &out));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.0f, 0.0f, 0.0f, 2.0e-3f, &out));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.0f, 0.0f, 0.0f, 0.5e-3f, &out));
}

void test_force_limit_clips_and_counts(void)
{
    cfg.force_max_n = 100.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 1.5f, 2.0f, 1e-3f, &out));  /* 530.4 N */
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 100.0f, out.u_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 530.4f, out.u_cmd_n);
    TEST_ASSERT_TRUE(out.saturated);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 0.5f, -2.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, -100.0f, out.u_n);
    TEST_ASSERT_EQUAL_UINT32(2u, comp.counters.saturations);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 1.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_FALSE(out.saturated);
}

/* Drive a sine set-point through a crude plant model (the compensator's
 * own belief, v' = (u - f)/m with f = 100 sgn(v)) under a tight limit; at
 * every step after a clipped one, the change of α̂ must not move the
 * commanded force further into the limit: -σ1 ẑ ρ Δα̂ has the opposite sign
 * of the clip, or is zero.  Also the rule must actually fire. */
void test_anti_windup_never_pushes_into_the_limit(void)
{
    cfg.force_max_n = 150.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    epac_friction_f32_t fr;
    epac_friction_init_f32(&fr, &cfg.model);
    float v = 0.0f;
    epac_comp_out_f32_t prev = {0};
    float rho_prev = 0.0f;
    unsigned violations = 0u;
    unsigned clipped_steps = 0u;
    for (int n = 0; n < 4000; n++) {
        const float t = (float)n * 1e-3f;
        const float vd = 2.0f * sinf(5.0f * t);
        const float vd_dot = 10.0f * cosf(5.0f * t);
        epac_comp_out_f32_t out;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(v, vd, vd_dot, 1e-3f, &out));
        if (n > 0 && prev.saturated) {
            clipped_steps++;
            const float dalpha = out.alpha_hat - prev.alpha_hat;
            const float du = -cfg.model.sigma1_ns_per_m * prev.zhat_m * rho_prev * dalpha;
            const float dir = (prev.u_cmd_n > 0.0f) ? 1.0f : -1.0f;
            if (du * dir > 0.0f) {
                violations++;
            }
        }
        rho_prev = epac_rho_f32(&fr, v);
        prev = out;
        const float f = 100.0f * ((v > 0.0f) ? 1.0f : ((v < 0.0f) ? -1.0f : 0.0f));
        v += 1e-3f * (out.u_n - f) / cfg.model.mass_kg;
    }
    TEST_ASSERT_GREATER_THAN_INT(100, (int)clipped_steps);
    TEST_ASSERT_GREATER_THAN_INT(0, (int)epac_compensator_frozen_count(&comp));
    TEST_ASSERT_EQUAL_INT(0, (int)violations);
    TEST_ASSERT_TRUE(isfinite(comp.out.alpha_hat));
}

/* A velocity so large that k m ṽ overflows float: the step must not emit a
 * non-finite force; it reports divergence, outputs 0 N and resets. */
void test_divergence_resets_and_outputs_zero(void)
{
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 0.0f, 0.0f, 1e-3f, &out));
    const epac_status_t st = step(3.0e37f, 0.0f, 0.0f, 1e-3f, &out);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_DIVERGED, st);
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 0.0f, out.u_n);
    TEST_ASSERT_EQUAL_UINT32(1u, comp.counters.diverged);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, comp.observer.zhat_m);
    TEST_ASSERT_FALSE(comp.observer.primed);
}

void test_reset_restores_alpha_hat0(void)
{
    cfg.gains.alpha_hat0 = 0.25f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    epac_comp_out_f32_t out;
    for (int n = 0; n < 500; n++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 1.2f, 0.0f, 1e-3f, &out));
    }
    TEST_ASSERT_TRUE(fabsf(out.alpha_hat - 0.25f) > 1e-4f);   /* it adapted */
    TEST_ASSERT_TRUE(fabsf(out.zhat_m) > 1e-3f);
    epac_compensator_reset_f32(&comp);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.25f, comp.adapt.alpha_hat);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, comp.observer.zhat_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, comp.observer.vhat_m_per_s);
    TEST_ASSERT_EQUAL_UINT32(500u, comp.counters.steps);   /* counters kept */
}

void test_skip_keeps_estimates(void)
{
    epac_comp_out_f32_t out;
    for (int n = 0; n < 200; n++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 1.2f, 0.0f, 1e-3f, &out));
    }
    const float zhat = comp.observer.zhat_m;
    const float ahat = comp.adapt.alpha_hat;
    epac_compensator_skip_f32(&comp);
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 0.0f, comp.out.u_n);
    /* next sample only re-primes the integration: estimates unchanged */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 1.2f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, zhat, out.zhat_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, ahat, out.alpha_hat);
}

/* Same inputs, same outputs, bit for bit; and a run split in two halves
 * over a copied instance equals the uninterrupted run. */
void test_deterministic(void)
{
    epac_compensator_f32_t a;
    epac_compensator_f32_t b;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&a, &cfg, NULL));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&b, &cfg, NULL));
    epac_comp_out_f32_t oa;
    epac_comp_out_f32_t ob;
    for (int n = 0; n < 1000; n++) {
        const float t = (float)n * 1e-3f;
        const epac_comp_in_f32_t in = {0.9f * sinf(3.0f * t), sinf(3.0f * t), 3.0f * cosf(3.0f * t), 1e-3f};
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_step_f32(&a, &in, &oa));
        if (n == 500) {
            /* all state lives in the instance: move it through a copy while
             * the original storage is scribbled over */
            epac_compensator_f32_t copy = b;
            memset(&b, 0xA5, sizeof(b));
            b = copy;
        }
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_step_f32(&b, &in, &ob));
        TEST_ASSERT_EQUAL_MEMORY(&oa, &ob, sizeof(oa));
    }
}

/* u_cmd exactly at the limit is applied as it is: not clipped, not counted.
 * First step, x̂ = 0, v = 0: u = m (v̇_d + k v_d) = 10 (10 + 100 * 0) = 100 N. */
void test_force_exactly_at_the_limit_is_not_saturated(void)
{
    cfg.force_max_n = 100.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.0f, 0.0f, 10.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 100.0f, out.u_cmd_n);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 100.0f, out.u_n);
    TEST_ASSERT_FALSE(out.saturated);
    TEST_ASSERT_EQUAL_UINT32(0u, comp.counters.saturations);
    /* a hair above it is clipped and counted */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.0f, 0.0f, 10.001f, 1e-3f, &out));
    TEST_ASSERT_TRUE(out.saturated);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 100.0f, out.u_n);
    TEST_ASSERT_EQUAL_UINT32(1u, comp.counters.saturations);
}

/* The robust mode's path too: u_cmd exactly at +/-force_max is applied as
 * it is, not counted as a saturation, and does not hold the next step's
 * adaptation (its anti-windup hold is for a clipped force only).  The limit
 * is set to the very command a run without one gives. */
void test_robust_force_exactly_at_the_limit_is_not_saturated(void)
{
    for (int sign = -1; sign <= 1; sign += 2) {
        cfg.mode = EPAC_MODE_ROBUST;
        cfg.force_max_n = 0.0f;
        const float acc = 10.0f * (float)sign;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
        epac_comp_out_f32_t out;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.0f, 0.0f, acc, 1e-3f, &out));
        const float u_free = out.u_cmd_n;
        TEST_ASSERT_FLOAT_WITHIN(0.01f, 100.0f * (float)sign, u_free);
        cfg.force_max_n = fabsf(u_free);
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.0f, 0.0f, acc, 1e-3f, &out));
        TEST_ASSERT_FLOAT_WITHIN(0.0f, u_free, out.u_cmd_n);
        TEST_ASSERT_FLOAT_WITHIN(0.0f, u_free, out.u_n);
        TEST_ASSERT_FALSE(out.saturated);
        TEST_ASSERT_EQUAL_UINT32(0u, comp.counters.saturations);
        /* the next step adapts (|v| above v_on): nothing held */
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.5f * (float)sign, 0.0f, 0.0f, 1e-3f, &out));
        TEST_ASSERT_EQUAL_UINT32(0u, comp.robust.counters.frozen_clip);
        TEST_ASSERT_EQUAL_UINT32(1u, comp.robust.counters.adapt_steps);
        TEST_ASSERT_EQUAL_UINT32(0u, epac_compensator_frozen_count(&comp));
    }
}

/* In the viscous and none modes α̂ is not in the control law, so clipping
 * says nothing about it: it keeps adapting (nothing frozen); the same run
 * in the adaptive mode does freeze it. */
void test_anti_windup_only_where_alpha_hat_is_in_the_law(void)
{
    const epac_mode_t modes[3] = {EPAC_MODE_VISCOUS, EPAC_MODE_NONE, EPAC_MODE_ADAPTIVE};
    for (int k = 0; k < 3; k++) {
        cfg.force_max_n = 150.0f;
        cfg.mode = modes[k];
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
        float v = 0.0f;
        for (int n = 0; n < 4000; n++) {
            const float t = (float)n * 1e-3f;
            epac_comp_out_f32_t out;
            TEST_ASSERT_EQUAL_INT(EPAC_OK, step(v, 2.0f * sinf(5.0f * t), 10.0f * cosf(5.0f * t),
                                                1e-3f, &out));
            const float f = 100.0f * ((v > 0.0f) ? 1.0f : ((v < 0.0f) ? -1.0f : 0.0f));
            v += 1e-3f * (out.u_n - f) / cfg.model.mass_kg;
        }
        TEST_ASSERT_GREATER_THAN_INT(100, (int)comp.counters.saturations);
        if (modes[k] == EPAC_MODE_ADAPTIVE) {
            TEST_ASSERT_GREATER_THAN_INT(0, (int)epac_compensator_frozen_count(&comp));
        } else {
            TEST_ASSERT_EQUAL_UINT32(0u, epac_compensator_frozen_count(&comp));
            TEST_ASSERT_TRUE(comp.out.alpha_hat != cfg.gains.alpha_hat0);
        }
    }
}

/* ---- the robust mode (EPAC_MODE_ROBUST, epac_robust.h) --------------------- */

/* First step: s = 0, a_cmd = 2 - (100 + (σ1 + σ2)/m) (1 - 1.5) = 52.52 (the
 * axis's damping left to it), f̂ = 10.4 v = 10.4 N, f̄ = f̂ + dt/2 (σ0 ż +
 * σ2 a_cmd) = 10.4 + 0.0005 (100 + 21.008) = 10.460504 N, u = 10 * 52.52 +
 * 10.460504 = 535.660504 N (tests/test_robust.c has the details). */
void test_robust_first_step_by_hand(void)
{
    cfg.mode = EPAC_MODE_ROBUST;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 1.5f, 2.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 535.660504f, out.u_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 535.660504f, out.u_cmd_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 1.0f, out.vhat_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, out.zhat_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, out.alpha_hat);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, out.e_o_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, -0.5f, out.vtilde_m_per_s);
    TEST_ASSERT_FALSE(out.saturated);
    TEST_ASSERT_EQUAL_UINT32(1u, comp.counters.steps);
    /* the paper's estimator does not run in this mode */
    TEST_ASSERT_FALSE(comp.observer.primed);
}

/* A 100 N limit: step 1 is clipped (535.660504 -> 100 N).  At step 2 the
 * robust predictor integrates the force that was applied, v̂ = 1 + 0.001 *
 * (100 - 10.460504)/10 = 1.00895395, and its adaptation is held; the hold is
 * counted where the drive and the SIL read the anti-windup count. */
void test_robust_limit_holds_adaptation_predictor_uses_applied_force(void)
{
    cfg.mode = EPAC_MODE_ROBUST;
    cfg.force_max_n = 100.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 1.5f, 2.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 100.0f, out.u_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 535.660504f, out.u_cmd_n);
    TEST_ASSERT_TRUE(out.saturated);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.1f, 1.5f, 2.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 1.00895395f, out.vhat_m_per_s);
    TEST_ASSERT_EQUAL_UINT32(1u, comp.robust.counters.frozen_clip);
    TEST_ASSERT_EQUAL_UINT32(1u, epac_compensator_frozen_count(&comp));
    TEST_ASSERT_EQUAL_UINT32(0u, comp.robust.counters.adapt_steps);
    TEST_ASSERT_EQUAL_MEMORY(comp.robust.theta0, comp.robust.theta, sizeof(comp.robust.theta));
    TEST_ASSERT_EQUAL_UINT32(2u, comp.counters.saturations);
    /* out of the limit: adaptation runs again */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.5f, 1.5f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.5f, 1.5f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_FALSE(out.saturated);
    TEST_ASSERT_TRUE(comp.robust.counters.adapt_steps >= 1u);
}

/* Bad inputs are refused before the mode's law (0 N, counted); a velocity
 * so large that m k ṽ overflows float makes the robust step report
 * divergence: 0 N, counted, the estimator back to its start. */
void test_robust_input_rejected_and_divergence_give_zero_force(void)
{
    cfg.mode = EPAC_MODE_ROBUST;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    epac_comp_out_f32_t out;
    for (int n = 0; n < 100; n++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 1.2f, 0.0f, 1e-3f, &out));
    }
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, step(NAN, 0.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 0.0f, out.u_n);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, step(1.0f, 0.0f, 0.0f, 5e-3f, &out));
    TEST_ASSERT_EQUAL_UINT32(2u, comp.counters.input_rejects);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 1.2f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_TRUE(fabsf(comp.robust.s_n) > 1e-3f);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_DIVERGED, step(3.0e37f, 0.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 0.0f, out.u_n);
    TEST_ASSERT_EQUAL_UINT32(1u, comp.counters.diverged);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, comp.robust.s_n);
    TEST_ASSERT_FALSE(comp.robust.primed);
    TEST_ASSERT_EQUAL_MEMORY(comp.robust.theta0, comp.robust.theta, sizeof(comp.robust.theta));
    /* and it steps again */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 1.5f, 2.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 535.660504f, out.u_n);
}

/* A lost sample: 0 N over the period, estimates kept, the next step only
 * re-primes (no prediction error from the unknown period). */
void test_robust_skip_keeps_estimates(void)
{
    cfg.mode = EPAC_MODE_ROBUST;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    epac_comp_out_f32_t out;
    for (int n = 0; n < 200; n++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 1.2f, 0.0f, 1e-3f, &out));
    }
    const float s = comp.robust.s_n;
    const float m_hat = comp.robust.theta[EPAC_ROB_MASS];
    epac_compensator_skip_f32(&comp);
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 0.0f, comp.out.u_n);
    TEST_ASSERT_FALSE(comp.robust.primed);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.3f, 1.2f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, s, comp.robust.s_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, m_hat, comp.robust.theta[EPAC_ROB_MASS]);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, out.e_o_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 1.3f, out.vhat_m_per_s);
}

/* Every output of a refused step is the zero-force output: u, u_cmd and the
 * saturated flag (which telemetry and the heartbeat report), and the
 * interval cannot be integrated: the next good sample starts afresh. */
void test_refused_sample_outputs_zero_and_restarts(void)
{
    cfg.force_max_n = 100.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.0f, 0.0f, 20.0f, 1e-3f, &out));   /* 200 N wanted */
    TEST_ASSERT_TRUE(out.saturated);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.01f, 0.0f, 20.0f, 1e-3f, &out));
    TEST_ASSERT_TRUE(comp.primed && comp.observer.primed);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, step(NAN, 0.0f, 20.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, out.u_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, out.u_cmd_n);
    TEST_ASSERT_FALSE(out.saturated);
    TEST_ASSERT_FALSE(comp.out.saturated);
    TEST_ASSERT_FALSE(comp.primed);
    TEST_ASSERT_FALSE(comp.observer.primed);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, comp.u_prev_n);
}

/* After init and after a reset the outputs are all zero but α̂, which is
 * α̂0 (what the status snapshot shows before the first step). */
void test_init_and_reset_start_from_alpha_hat0(void)
{
    cfg.gains.alpha_hat0 = 0.5f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    for (int pass = 0; pass < 2; pass++) {
        TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.5f, comp.out.alpha_hat);
        TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, comp.out.u_n);
        TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, comp.out.u_cmd_n);
        TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, comp.out.vhat_m_per_s);
        TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, comp.out.zhat_m);
        TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, comp.out.e_o_m_per_s);
        TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, comp.out.vtilde_m_per_s);
        TEST_ASSERT_FALSE(comp.out.saturated);
        TEST_ASSERT_FALSE(comp.primed);
        epac_comp_out_f32_t out;
        for (int n = 0; n < 50; n++) {
            TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.3f, 1.0f, 2.0f, 1e-3f, &out));
        }
        TEST_ASSERT_TRUE(comp.out.vhat_m_per_s != 0.0f && comp.out.u_n != 0.0f);
        epac_compensator_reset_f32(&comp);
    }
}

/* Storage that init never reached (here filled with 0xFF) is refused:
 * EPAC_ERR_STATE and the zero output, whatever the output held before. */
void test_storage_never_initialised_is_refused(void)
{
    memset(&comp, 0xFF, sizeof(comp));
    epac_comp_out_f32_t out;
    memset(&out, 0x55, sizeof(out));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE, step(0.0f, 1.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, out.u_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, out.u_cmd_n);
    TEST_ASSERT_FALSE(out.saturated);
}

/* A blown-up α̂ is caught: diverged, counted, reset to α̂0, 0 N. */
void test_non_finite_alpha_hat_is_diverged(void)
{
    cfg.force_max_n = 100.0f;   /* an infinite command would be clipped, not caught */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.3f, 1.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.3f, 1.0f, 0.0f, 1e-3f, &out));
    comp.adapt.alpha_hat = INFINITY;
    comp.primed = false;            /* no eq. (17) update before the check */
    comp.observer.primed = false;   /* and an observer that only primes: it cannot tell */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_DIVERGED, step(0.3f, 1.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_EQUAL_UINT32(1u, comp.counters.diverged);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, out.u_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, cfg.gains.alpha_hat0, comp.adapt.alpha_hat);
}

/* A diverged observer (its state made non-finite) is caught the same way. */
void test_observer_divergence_resets(void)
{
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.3f, 1.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.3f, 1.0f, 0.0f, 1e-3f, &out));
    comp.observer.vhat_m_per_s = INFINITY;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_DIVERGED, step(0.3f, 1.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_EQUAL_UINT32(1u, comp.counters.diverged);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, out.u_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, comp.observer.vhat_m_per_s);
    TEST_ASSERT_FALSE(comp.primed);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.3f, 1.0f, 0.0f, 1e-3f, &out));   /* and goes on */
}

/* A finite but absurd v̇_d (3e38 m/s^2) makes m v̇_d overflow to inf: with no
 * force limit that is a diverged step with 0 N, never an infinite command;
 * with a limit it is clipped like any other. */
void test_absurd_feedforward_is_diverged_not_inf(void)
{
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.3f, 1.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.3f, 1.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_TRUE(comp.primed && comp.observer.vhat_m_per_s != 0.0f);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_DIVERGED, step(0.0f, 0.0f, 3.0e38f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, out.u_n);
    TEST_ASSERT_EQUAL_UINT32(1u, comp.counters.diverged);
    TEST_ASSERT_EQUAL_UINT32(2u, comp.counters.steps);
    TEST_ASSERT_FALSE(comp.primed);   /* reset: it starts afresh */
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, comp.observer.vhat_m_per_s);
    cfg.force_max_n = 100.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.0f, 0.0f, 3.0e38f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 100.0f, out.u_n);
    TEST_ASSERT_TRUE(out.saturated);
}

/* The smallest limits in range (0.05 N) apply like any other. */
void test_tiny_force_limit_applies(void)
{
    cfg.force_max_n = 0.05f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.0f, 0.0f, 10.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.05f, out.u_n);
    TEST_ASSERT_TRUE(out.saturated);
}

/* The negative side of the limit: -100 N exactly is applied as it is; a hair
 * beyond it is clipped to -100 N, flagged and counted. */
void test_negative_limit_exactly_and_beyond(void)
{
    cfg.force_max_n = 100.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.0f, 0.0f, -10.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, -100.0f, out.u_n);
    TEST_ASSERT_FALSE(out.saturated);
    TEST_ASSERT_EQUAL_UINT32(0u, comp.counters.saturations);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.0f, 0.0f, -10.001f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, -100.0f, out.u_n);
    TEST_ASSERT_TRUE(out.saturated);
    TEST_ASSERT_TRUE(comp.out.saturated);
    TEST_ASSERT_TRUE(comp.pending.sat_dir < 0);   /* eq. (17)'s anti-windup sees the side */
    TEST_ASSERT_EQUAL_UINT32(1u, comp.counters.saturations);
}

#define COMP_C "firmware/src/epac_compensator_f32.c"

/* Programmer bugs trip EPAC_ASSERT: a NULL instance, config or input (a NULL
 * output is allowed: the step's output stays in comp.out). */
void test_programmer_bugs_assert(void)
{
    const epac_comp_in_f32_t in = {.v_m_per_s = 0.0f, .vd_m_per_s = 0.0f,
                                   .vd_dot_m_per_s2 = 0.0f, .dt_s = cfg.dt_s};
    epac_comp_out_f32_t out;
    EXPECT_EPAC_ASSERT(COMP_C, (void)epac_compensator_init_f32(NULL, &cfg, NULL));
    EXPECT_EPAC_ASSERT(COMP_C, (void)epac_compensator_init_f32(&comp, NULL, NULL));
    EXPECT_EPAC_ASSERT(COMP_C, epac_compensator_skip_f32(NULL));
    EXPECT_EPAC_ASSERT(COMP_C, epac_compensator_reset_f32(NULL));
    EXPECT_EPAC_ASSERT(COMP_C, (void)epac_compensator_step_f32(NULL, &in, &out));
    EXPECT_EPAC_ASSERT(COMP_C, (void)epac_compensator_step_f32(&comp, NULL, &out));
}

/* The PI mode through the compensator (epac_pi.h for the law): m = 10,
 * k = 100, k_i = 9794, force_max = 100 N.  v = 0 with v_d = 1: ṽ = -1,
 * I = ṽ dt = -1e-3, u_cmd = 10 (100 + 9.794) = 1097.94 N, clipped to +100.
 * The next step at +limit with ṽ < 0 would wind further: held, and counted
 * as the active mode's anti-windup hold.  Then ṽ = +1: integrates (away
 * from +limit), u_cmd = 10 (-100 - 9794 * 0) = -1000 -> -100; the step
 * after it at -limit with ṽ > 0 is held: the limit's side matters. */
void test_pi_mode_through_the_compensator(void)
{
    cfg.mode = EPAC_MODE_PI;
    cfg.force_max_n = 100.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.0f, 1.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 1097.94f, out.u_cmd_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 100.0f, out.u_n);
    TEST_ASSERT_TRUE(out.saturated);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, -1.0f, out.vtilde_m_per_s);
    /* no observer in this mode: its outputs are 0 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, out.vhat_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, out.zhat_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, out.alpha_hat);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, out.e_o_m_per_s);
    TEST_ASSERT_EQUAL_UINT32(1u, comp.counters.steps);
    TEST_ASSERT_EQUAL_UINT32(1u, comp.counters.saturations);
    TEST_ASSERT_EQUAL_UINT32(0u, epac_compensator_frozen_count(&comp));

    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.0f, 1.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_EQUAL_UINT32(1u, epac_compensator_frozen_count(&comp));      /* held at +limit */
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, -1.0e-3f, comp.pi.i_m);

    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.0f, -1.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_EQUAL_UINT32(1u, epac_compensator_frozen_count(&comp));      /* away from +limit */
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, comp.pi.i_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, -1000.0f, out.u_cmd_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, -100.0f, out.u_n);
    TEST_ASSERT_EQUAL_UINT32(3u, comp.counters.saturations);   /* every step so far */

    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.0f, -1.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_EQUAL_UINT32(2u, epac_compensator_frozen_count(&comp));      /* held at -limit */
    TEST_ASSERT_FLOAT_WITHIN(TOL_STATE, 0.0f, comp.pi.i_m);
    TEST_ASSERT_EQUAL_UINT32(4u, comp.counters.steps);

    /* within the limit: not saturated, not counted */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.0f, 0.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_FALSE(out.saturated);
    TEST_ASSERT_EQUAL_UINT32(4u, comp.counters.saturations);    /* unchanged */
}

/* A finite but absurd feed-forward (m v̇_d beyond the float range) is a
 * divergence in the PI mode too: 0 N, counted, not an infinite force. */
void test_pi_absurd_feedforward_is_diverged(void)
{
    cfg.mode = EPAC_MODE_PI;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_DIVERGED, step(0.0f, 0.0f, 3.0e38f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, out.u_n);
    TEST_ASSERT_EQUAL_UINT32(1u, comp.counters.diverged);
}

/* The PI mode reads the last step's limit side (anti-windup), so a reset
 * must clear it: the first step, v = 1 above v_d = 0 (ṽ = +1), integrates,
 * I = 1e-3, u = 10 (-100 - 9794e-3) = -1097.94 N (a stale "clipped at
 * -limit" would hold I at 0: -1000 N); likewise below the set-point. */
void test_pi_first_step_after_reset_is_not_clipped(void)
{
    cfg.mode = EPAC_MODE_PI;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 0.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, -1097.94f, out.u_n);
    epac_compensator_reset_f32(&comp);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.0f, 1.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 1097.94f, out.u_n);
    TEST_ASSERT_EQUAL_UINT32(0u, epac_compensator_frozen_count(&comp));
}

/* The read-only view (epac_compensator_output, _estimates): the outputs
 * are the step's own; the estimates exist in the robust mode only and are
 * the robust instance's θ̂, its box p_min θ0 .. p_max θ0 (defaults 0.5, 2)
 * and f̂_m + f_M - f_m. */
void test_read_only_outputs_and_estimates(void)
{
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 1.5f, 2.0f, 1e-3f, &out));
    const epac_comp_out_f32_t *o = epac_compensator_output(&comp);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, out.u_n, o->u_n);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, out.alpha_hat, o->alpha_hat);
    epac_robust_estimates_t e;
    memset(&e, 0x5a, sizeof(e));
    const epac_robust_estimates_t before = e;
    TEST_ASSERT_FALSE(epac_compensator_estimates(&comp, &e));  /* adaptive: none */
    TEST_ASSERT_EQUAL_MEMORY(&before, &e, sizeof(e));

    cfg.mode = EPAC_MODE_ROBUST;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    for (int n = 0; n < 300; n++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1.0f, 1.2f, 0.0f, 1e-3f, &out));
    }
    TEST_ASSERT_TRUE(epac_compensator_estimates(&comp, &e));
    const float theta0[EPAC_ROB_NPAR] = {cfg.model.mass_kg, cfg.model.sigma0_n_per_m,
                                         cfg.model.fc_n, cfg.model.sigma1_ns_per_m,
                                         cfg.model.sigma2_ns_per_m};
    bool moved = false;
    for (int i = 0; i < EPAC_ROB_NPAR; i++) {
        TEST_ASSERT_FLOAT_WITHIN(0.0f, comp.robust.theta[i], e.theta[i]);
        TEST_ASSERT_FLOAT_WITHIN(1e-6f * theta0[i], cfg.robust.p_min * theta0[i], e.lo[i]);
        TEST_ASSERT_FLOAT_WITHIN(1e-6f * theta0[i], cfg.robust.p_max * theta0[i], e.hi[i]);
        moved = moved || (e.theta[i] != theta0[i]);
    }
    TEST_ASSERT_TRUE(moved);     /* 300 steps of a 0.2 m/s error adapt something */
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, e.theta[EPAC_ROB_FC] + cfg.model.fs_n - cfg.model.fc_n,
                             e.f_max_n);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, out.zhat_m, epac_compensator_output(&comp)->zhat_m);
}

/* The force mode: the force step's force is f_d within +/-force_max,
 * counted and flagged as a saturation where clipped, no estimator outputs;
 * a bad input is refused with 0 N; the mode's own step
 * (epac_compensator_step_f32, its stop ramps) is the PI law's, told on
 * which side the force step was clipped. */
void test_force_mode_step_is_the_set_point_within_the_limit(void)
{
    cfg.mode = EPAC_MODE_FORCE;
    cfg.force_max_n = 100.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&comp, &cfg, NULL));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, comp.out.alpha_hat);
    epac_comp_out_f32_t out;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_force_step_f32(&comp, 0.5f, 42.5f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 42.5f, out.u_n);
    TEST_ASSERT_FALSE(out.saturated);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, out.vhat_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, out.zhat_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, out.alpha_hat);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, out.e_o_m_per_s);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_force_step_f32(&comp, 0.5f, 100.0f, 1e-3f, NULL));
    TEST_ASSERT_FALSE(comp.out.saturated);   /* exactly at the limit */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_force_step_f32(&comp, 0.5f, -250.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, -100.0f, out.u_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, -250.0f, out.u_cmd_n);
    TEST_ASSERT_TRUE(out.saturated);
    TEST_ASSERT_EQUAL_UINT32(1u, comp.counters.saturations);
    TEST_ASSERT_EQUAL_UINT32(3u, comp.counters.steps);
    /* bad inputs: 0 N, counted */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, epac_compensator_force_step_f32(&comp, 0.5f, NAN, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, out.u_n);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, epac_compensator_force_step_f32(&comp, INFINITY, 1.0f, 1e-3f, &out));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, epac_compensator_force_step_f32(&comp, 0.0f, 1.0f, 1.0f, &out));
    TEST_ASSERT_EQUAL_UINT32(3u, comp.counters.input_rejects);
    /* clipped at -limit, then the PI law (a stop ramp): v = 0 above
     * v_d = -1 (ṽ = +1) would wind further into -limit: held */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_force_step_f32(&comp, 0.0f, -250.0f, 1e-3f, &out));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0.0f, -1.0f, 0.0f, 1e-3f, &out));
    TEST_ASSERT_EQUAL_UINT32(1u, epac_compensator_frozen_count(&comp));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, -100.0f, out.u_n);   /* m (-k * 1) = -1000 -> -100 */
    /* never built: refused */
    epac_compensator_f32_t raw;
    memset(&raw, 0, sizeof(raw));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE, epac_compensator_force_step_f32(&raw, 0.0f, 1.0f, 1e-3f, &out));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, out.u_n);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_bad_config_names_field_and_outputs_zero);
    RUN_TEST(test_first_step_adaptive_by_hand);
    RUN_TEST(test_first_step_modes_by_hand);
    RUN_TEST(test_second_step_integrates);
    RUN_TEST(test_input_rejected_gives_zero_force);
    RUN_TEST(test_dt_limits);
    RUN_TEST(test_force_limit_clips_and_counts);
    RUN_TEST(test_anti_windup_never_pushes_into_the_limit);
    RUN_TEST(test_divergence_resets_and_outputs_zero);
    RUN_TEST(test_reset_restores_alpha_hat0);
    RUN_TEST(test_skip_keeps_estimates);
    RUN_TEST(test_deterministic);
    RUN_TEST(test_force_exactly_at_the_limit_is_not_saturated);
    RUN_TEST(test_robust_force_exactly_at_the_limit_is_not_saturated);
    RUN_TEST(test_anti_windup_only_where_alpha_hat_is_in_the_law);
    RUN_TEST(test_robust_first_step_by_hand);
    RUN_TEST(test_robust_limit_holds_adaptation_predictor_uses_applied_force);
    RUN_TEST(test_robust_input_rejected_and_divergence_give_zero_force);
    RUN_TEST(test_robust_skip_keeps_estimates);
    RUN_TEST(test_programmer_bugs_assert);
    RUN_TEST(test_refused_sample_outputs_zero_and_restarts);
    RUN_TEST(test_init_and_reset_start_from_alpha_hat0);
    RUN_TEST(test_storage_never_initialised_is_refused);
    RUN_TEST(test_non_finite_alpha_hat_is_diverged);
    RUN_TEST(test_observer_divergence_resets);
    RUN_TEST(test_absurd_feedforward_is_diverged_not_inf);
    RUN_TEST(test_tiny_force_limit_applies);
    RUN_TEST(test_negative_limit_exactly_and_beyond);
    RUN_TEST(test_pi_mode_through_the_compensator);
    RUN_TEST(test_pi_absurd_feedforward_is_diverged);
    RUN_TEST(test_pi_first_step_after_reset_is_not_clipped);
    RUN_TEST(test_read_only_outputs_and_estimates);
    RUN_TEST(test_force_mode_step_is_the_set_point_within_the_limit);
    return UNITY_END();
}
