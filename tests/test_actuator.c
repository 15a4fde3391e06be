/*
 * test_actuator.c - the SIL actuator (sil/sil_actuator.c) and how the world
 * (sil/sil_world.c) applies it: force limit, exact first-order lag against
 * exp(-t/tau), bad input; world substeps, held command, applied force log.
 */
#include "unity.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "sil_actuator.h"
#include "sil_world.h"

#define TOL_EXACT_N   1e-12  /* closed-form forces, N */
#define TOL_LAG_N     1e-11  /* lag vs exp() after many steps, N */

static sil_actuator_config_t cfg;
static sil_actuator_t act;

void setUp(void)
{
    sil_actuator_config_default(&cfg);
    memset(&act, 0, sizeof(act));
}

void tearDown(void)
{
}

static void test_config_validate(void)
{
    const char *bad = "unset";
    TEST_ASSERT_EQUAL_INT(0, sil_actuator_config_validate(&cfg, &bad));
    TEST_ASSERT_TRUE(bad == NULL);
    cfg.force_max_n = -1.0;
    TEST_ASSERT_EQUAL_INT(-1, sil_actuator_config_validate(&cfg, &bad));
    TEST_ASSERT_EQUAL_STRING("force_max_n", bad);
    cfg.force_max_n = NAN;
    TEST_ASSERT_EQUAL_INT(-1, sil_actuator_init(&act, &cfg, &bad));
    TEST_ASSERT_EQUAL_STRING("force_max_n", bad);
    cfg.force_max_n = 10.0;
    cfg.tau_s = -0.1;
    TEST_ASSERT_EQUAL_INT(-1, sil_actuator_config_validate(&cfg, &bad));
    TEST_ASSERT_EQUAL_STRING("tau_s", bad);
    cfg.tau_s = INFINITY;
    TEST_ASSERT_EQUAL_INT(-1, sil_actuator_config_validate(&cfg, &bad));
    TEST_ASSERT_EQUAL_STRING("tau_s", bad);
    TEST_ASSERT_EQUAL_INT(-1, sil_actuator_config_validate(NULL, &bad));
    TEST_ASSERT_EQUAL_STRING("cfg", bad);
}

static void test_ideal_passes_command_through(void)
{
    TEST_ASSERT_EQUAL_INT(0, sil_actuator_init(&act, &cfg, NULL));
    TEST_ASSERT_TRUE(sil_actuator_apply(&act, 1234.5, 1e-4) == 1234.5);
    TEST_ASSERT_TRUE(sil_actuator_apply(&act, -1e6, 1e-4) == -1e6);
}

static void test_force_limit(void)
{
    cfg.force_max_n = 100.0;
    TEST_ASSERT_EQUAL_INT(0, sil_actuator_init(&act, &cfg, NULL));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 100.0, sil_actuator_apply(&act, 150.0, 1e-4));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, -100.0, sil_actuator_apply(&act, -1e9, 1e-4));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 50.0, sil_actuator_apply(&act, 50.0, 1e-4));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 100.0, sil_actuator_apply(&act, 100.0, 1e-4));
    TEST_ASSERT_EQUAL_INT(0, sil_actuator_reset(&act, 500.0));   /* reset clips too */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 100.0, act.y_n);
}

static void test_lag_step_response_matches_exp(void)
{
    const double tau = 0.05;
    const double h = 1e-3;
    const double u = 10.0;
    cfg.tau_s = tau;
    TEST_ASSERT_EQUAL_INT(0, sil_actuator_init(&act, &cfg, NULL));
    double integral = 0.0;
    for (int k = 1; k <= 300; k++) {
        const double mean = sil_actuator_apply(&act, u, h);
        const double t = (double)k * h;
        /* end of substep: exact exponential */
        TEST_ASSERT_DOUBLE_WITHIN(TOL_LAG_N, u * (1.0 - exp(-t / tau)), act.y_n);
        /* returned force: exact mean over the substep */
        const double expect_mean = u * (1.0 - (tau / h) * (exp(-(t - h) / tau) - exp(-t / tau)));
        TEST_ASSERT_DOUBLE_WITHIN(TOL_LAG_N, expect_mean, mean);
        integral += mean * h;
    }
    /* the impulse delivered equals the integral of the continuous response */
    const double t_end = 0.3;
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, u * (t_end - tau * (1.0 - exp(-t_end / tau))), integral);
}

static void test_lag_is_independent_of_substep(void)
{
    cfg.tau_s = 0.02;
    sil_actuator_t b;
    TEST_ASSERT_EQUAL_INT(0, sil_actuator_init(&act, &cfg, NULL));
    TEST_ASSERT_EQUAL_INT(0, sil_actuator_init(&b, &cfg, NULL));
    TEST_ASSERT_EQUAL_INT(0, sil_actuator_reset(&act, -3.0));
    TEST_ASSERT_EQUAL_INT(0, sil_actuator_reset(&b, -3.0));
    (void)sil_actuator_apply(&act, 7.0, 0.01);
    for (int i = 0; i < 10; i++) {
        (void)sil_actuator_apply(&b, 7.0, 0.001);
    }
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, act.y_n, b.y_n);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 7.0 + (-3.0 - 7.0) * exp(-0.5), act.y_n);
}

static void test_limit_then_lag_stays_within_limit(void)
{
    cfg.force_max_n = 100.0;
    cfg.tau_s = 0.01;
    TEST_ASSERT_EQUAL_INT(0, sil_actuator_init(&act, &cfg, NULL));
    double f = 0.0;
    for (int k = 0; k < 2000; k++) {
        f = sil_actuator_apply(&act, 1e4, 1e-4);
        TEST_ASSERT_TRUE(f <= 100.0 && act.y_n <= 100.0);
    }
    TEST_ASSERT_DOUBLE_WITHIN(1e-6, 100.0, f);
}

static void test_bad_apply_is_rejected(void)
{
    cfg.tau_s = 0.01;
    cfg.force_max_n = 50.0;
    TEST_ASSERT_EQUAL_INT(0, sil_actuator_init(&act, &cfg, NULL));
    TEST_ASSERT_EQUAL_INT(0, sil_actuator_reset(&act, 20.0));
    /* NaN is not clamped into the limit, it is refused */
    TEST_ASSERT_TRUE(isnan(sil_actuator_apply(&act, NAN, 1e-3)));
    TEST_ASSERT_TRUE(isnan(sil_actuator_apply(&act, INFINITY, 1e-3)));
    TEST_ASSERT_TRUE(isnan(sil_actuator_apply(&act, 1.0, 0.0)));
    TEST_ASSERT_TRUE(isnan(sil_actuator_apply(&act, 1.0, -1e-3)));
    TEST_ASSERT_TRUE(isnan(sil_actuator_apply(&act, 1.0, NAN)));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 20.0, act.y_n);
    TEST_ASSERT_EQUAL_INT(-1, sil_actuator_reset(&act, NAN));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 20.0, act.y_n);
}

/* ---- the actuator inside the world ------------------------------------------ */

static void test_world_config_validate(void)
{
    sil_world_config_t wc;
    sil_world_config_default(&wc);
    const char *bad = "unset";
    TEST_ASSERT_EQUAL_INT(0, sil_world_config_validate(&wc, &bad));
    TEST_ASSERT_EQUAL_UINT32(10u, wc.substeps);
    wc.substeps = 0u;
    TEST_ASSERT_EQUAL_INT(-1, sil_world_config_validate(&wc, &bad));
    TEST_ASSERT_EQUAL_STRING("substeps", bad);
    wc.substeps = 1u;
    wc.actuator.tau_s = -1.0;
    TEST_ASSERT_EQUAL_INT(-1, sil_world_config_validate(&wc, &bad));
    TEST_ASSERT_EQUAL_STRING("tau_s", bad);
    wc.actuator.tau_s = 0.0;
    wc.plant.sigma1_ns_per_m = 0.0;
    sil_world_t w;
    TEST_ASSERT_EQUAL_INT(-1, sil_world_init(&w, &wc, &bad));
    TEST_ASSERT_EQUAL_STRING("sigma1_ns_per_m", bad);
    wc.plant.sigma1_ns_per_m = 10.0;
    wc.sensor.noise_std_m_per_s = NAN;
    TEST_ASSERT_EQUAL_INT(-1, sil_world_init(&w, &wc, &bad));
    TEST_ASSERT_EQUAL_STRING("noise_std_m_per_s", bad);
}

static void test_world_advance_equals_substepped_plant(void)
{
    sil_world_config_t wc;
    sil_world_config_default(&wc);
    wc.substeps = 7u;
    sil_world_t w;
    TEST_ASSERT_EQUAL_INT(0, sil_world_init(&w, &wc, NULL));
    sil_plant_t pl;
    TEST_ASSERT_EQUAL_INT(0, sil_plant_init(&pl, &wc.plant));
    const double dt = 1e-3;
    for (int k = 0; k < 200; k++) {
        const double u = 300.0 * sin(0.01 * (double)k);
        TEST_ASSERT_EQUAL_INT(0, sil_world_advance(&w, u, dt));
        for (unsigned i = 0; i < 7u; i++) {
            TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, u, dt / 7.0));
        }
        TEST_ASSERT_TRUE(sil_world_applied_force_n(&w) == u);
    }
    TEST_ASSERT_EQUAL_MEMORY(&pl.s, sil_world_state(&w), sizeof(pl.s));
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 0.2, sil_world_time_s(&w));
}

static void test_world_applies_limit_and_lag(void)
{
    sil_world_config_t wc;
    sil_world_config_default(&wc);
    wc.actuator.force_max_n = 20.0;
    sil_world_t w;
    TEST_ASSERT_EQUAL_INT(0, sil_world_init(&w, &wc, NULL));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 0.0, sil_world_applied_force_n(&w));
    TEST_ASSERT_EQUAL_INT(0, sil_world_advance(&w, 1000.0, 1e-3));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 20.0, sil_world_applied_force_n(&w));

    wc.actuator.force_max_n = 0.0;
    wc.actuator.tau_s = 0.01;
    TEST_ASSERT_EQUAL_INT(0, sil_world_init(&w, &wc, NULL));
    TEST_ASSERT_EQUAL_INT(0, sil_world_advance(&w, 100.0, 1e-3));
    /* last of 10 substeps of 1e-4 s: mean of the lag over [0.9, 1.0] ms */
    const double tau = 0.01;
    const double expect = 100.0 * (1.0 - (tau / 1e-4) * (exp(-0.9e-3 / tau) - exp(-1e-3 / tau)));
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, expect, sil_world_applied_force_n(&w));
}

static void test_world_rejects_bad_advance(void)
{
    sil_world_config_t wc;
    sil_world_config_default(&wc);
    sil_world_t w;
    TEST_ASSERT_EQUAL_INT(0, sil_world_init(&w, &wc, NULL));
    TEST_ASSERT_EQUAL_INT(0, sil_world_advance(&w, 500.0, 1e-3));
    const sil_plant_state_t before = *sil_world_state(&w);
    TEST_ASSERT_EQUAL_INT(-1, sil_world_advance(&w, NAN, 1e-3));
    TEST_ASSERT_EQUAL_INT(-1, sil_world_advance(&w, -INFINITY, 1e-3));
    TEST_ASSERT_EQUAL_INT(-1, sil_world_advance(&w, 1.0, 0.0));
    TEST_ASSERT_EQUAL_INT(-1, sil_world_advance(&w, 1.0, NAN));
    TEST_ASSERT_EQUAL_INT(-1, sil_world_advance(&w, 1.0, -1e-3));
    TEST_ASSERT_EQUAL_MEMORY(&before, sil_world_state(&w), sizeof(before));
    TEST_ASSERT_DOUBLE_WITHIN(1e-15, 1e-3, sil_world_time_s(&w));
    sil_plant_state_t bad = before;
    bad.v_m_per_s = NAN;
    TEST_ASSERT_EQUAL_INT(-1, sil_world_reset(&w, &bad));
    TEST_ASSERT_EQUAL_INT(-1, sil_world_reset(&w, NULL));
    TEST_ASSERT_EQUAL_MEMORY(&before, sil_world_state(&w), sizeof(before));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_config_validate);
    RUN_TEST(test_ideal_passes_command_through);
    RUN_TEST(test_force_limit);
    RUN_TEST(test_lag_step_response_matches_exp);
    RUN_TEST(test_lag_is_independent_of_substep);
    RUN_TEST(test_limit_then_lag_stays_within_limit);
    RUN_TEST(test_bad_apply_is_rejected);
    RUN_TEST(test_world_config_validate);
    RUN_TEST(test_world_advance_equals_substepped_plant);
    RUN_TEST(test_world_applies_limit_and_lag);
    RUN_TEST(test_world_rejects_bad_advance);
    return UNITY_END();
}
