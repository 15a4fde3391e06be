/*
 * test_plant_sim.c - the plant under a force history (sil/sil_plant_sim.c):
 * the same states as sil_plant_rk4_step run by hand, step for step, to the
 * bit; the quasi-static pre-sliding of eqs. (2)-(3) (a slow ramp far below
 * break-away moves the mass by u / sigma0); and every refusal.
 */
#include "unity.h"

#include <math.h>
#include <string.h>

#include "sil_plant.h"
#include "sil_plant_sim.h"

#define N_STEPS 400u

/* m, sigma0, sigma1, sigma2, f_m, f_M, v_s, k_ba: stiff bristles (z_ss 0.5 mm) */
static const double PARAMS[SIL_PLANT_SIM_NPARAMS] = {10.0, 1e5, 300.0, 0.4, 50.0, 75.0,
                                                     5e-3, 0.7169};

void setUp(void)
{
}

void tearDown(void)
{
}

static void test_the_states_are_sil_plant_rk4_steps(void)
{
    static double u[N_STEPS];
    static double x[N_STEPS + 1u];
    static double v[N_STEPS + 1u];
    for (unsigned i = 0u; i < N_STEPS; i++) {
        u[i] = 120.0 * sin(0.05 * (double)i);          /* sliding both ways */
    }
    TEST_ASSERT_EQUAL_INT(0, sil_plant_simulate(PARAMS, 0.01, 1e-4, u, N_STEPS, 1e-3, 10, x, v));
    sil_plant_params_t p;
    sil_plant_sim_params(PARAMS, &p);
    TEST_ASSERT_TRUE(p.mass_kg == PARAMS[0] && p.sigma0_n_per_m == PARAMS[1] &&
                     p.sigma1_ns_per_m == PARAMS[2] && p.sigma2_ns_per_m == PARAMS[3] &&
                     p.fc_n == PARAMS[4] && p.fs_n == PARAMS[5] &&
                     p.vs_m_per_s == PARAMS[6] && p.k_ba == PARAMS[7] && p.delta == 2.0);
    sil_plant_t pl;
    TEST_ASSERT_EQUAL_INT(0, sil_plant_init(&pl, &p));
    const sil_plant_state_t s0 = {.x_m = 0.0, .v_m_per_s = 0.01, .z_m = 1e-4};
    TEST_ASSERT_EQUAL_INT(0, sil_plant_start(&pl, &s0));
    TEST_ASSERT_TRUE(x[0] == 0.0 && v[0] == 0.01);
    for (unsigned i = 0u; i < N_STEPS; i++) {
        for (int k = 0; k < 10; k++) {
            TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, u[i], 1e-4));
        }
        TEST_ASSERT_EQUAL_MEMORY(&pl.s.x_m, &x[i + 1u], sizeof(double));
        TEST_ASSERT_EQUAL_MEMORY(&pl.s.v_m_per_s, &v[i + 1u], sizeof(double));
    }
}

/* A ramp to 20 N over 2 s (z_ba = k_ba f_M / sigma0 = 0.54 mm is never
 * reached: z = u / sigma0 <= 0.2 mm): alpha = 0, the bristles are a spring,
 * and the mass follows u / sigma0 within the ramp's dynamic lag (m a and
 * sigma1 z' are tiny at 10 N/s) */
static void test_a_slow_ramp_below_break_away_is_elastic(void)
{
    static double u[2000];
    static double x[2001];
    static double v[2001];
    for (unsigned i = 0u; i < 2000u; i++) {
        u[i] = 20.0 * (double)i / 2000.0;
    }
    TEST_ASSERT_EQUAL_INT(0, sil_plant_simulate(PARAMS, 0.0, 0.0, u, 2000u, 1e-3, 10, x, v));
    for (unsigned i = 200u; i <= 2000u; i += 200u) {
        const double want = u[i - 1u] / PARAMS[1];
        TEST_ASSERT_DOUBLE_WITHIN(0.02 * want + 2e-8, want, x[i]);
    }
}

static void test_refusals(void)
{
    double u[2] = {1.0, 2.0};
    double x[3] = {7.0, 7.0, 7.0};
    double v[3] = {7.0, 7.0, 7.0};
    double bad[SIL_PLANT_SIM_NPARAMS];
    memcpy(bad, PARAMS, sizeof(bad));
    bad[1] = -1.0;                                   /* sigma0 < 0 */
    TEST_ASSERT_EQUAL_INT(-1, sil_plant_simulate(bad, 0.0, 0.0, u, 2u, 1e-3, 10, x, v));
    TEST_ASSERT_EQUAL_INT(-1, sil_plant_simulate(PARAMS, 0.0, 0.0, u, 0u, 1e-3, 10, x, v));
    TEST_ASSERT_EQUAL_INT(-1, sil_plant_simulate(PARAMS, 0.0, 0.0, u, 2u, 0.0, 10, x, v));
    TEST_ASSERT_EQUAL_INT(-1, sil_plant_simulate(PARAMS, 0.0, 0.0, u, 2u, 1e-3, 0, x, v));
    TEST_ASSERT_EQUAL_INT(-1, sil_plant_simulate(PARAMS, NAN, 0.0, u, 2u, 1e-3, 10, x, v));
    TEST_ASSERT_EQUAL_INT(-1, sil_plant_simulate(NULL, 0.0, 0.0, u, 2u, 1e-3, 10, x, v));
    TEST_ASSERT_EQUAL_INT(-1, sil_plant_simulate(PARAMS, 0.0, 0.0, u, 2u, 1e-3, 10, NULL, v));
    u[1] = INFINITY;
    TEST_ASSERT_EQUAL_INT(-1, sil_plant_simulate(PARAMS, 0.0, 0.0, u, 2u, 1e-3, 10, x, v));
    /* nothing written by a refusal */
    for (unsigned i = 0u; i < 3u; i++) {
        TEST_ASSERT_TRUE(x[i] == 7.0 && v[i] == 7.0);
    }
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_the_states_are_sil_plant_rk4_steps);
    RUN_TEST(test_a_slow_ramp_below_break_away_is_elastic);
    RUN_TEST(test_refusals);
    return UNITY_END();
}
