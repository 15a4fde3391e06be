/*
 * test_adapt.c - the adaptation law of eq. (17), explicit Euler, with the
 * conditional-integration anti-windup rule (firmware/src/epac_adapt_f32.c):
 *
 *   α̂ += dt γ (e_o + σ1 ṽ / m) ẑ ρ;   skipped (and counted) when the force was
 *   clipped at sat_dir and the change it makes in u, -σ1 ẑ ρ Δα̂, points further
 *   into that limit.
 *
 * Defaults: γ = 0.1 s/m^2, σ1/m = 10/10 = 1 1/s.
 */
#include "unity.h"
#include "expect_assert.h"

#include <math.h>
#include <stdint.h>

#include "epac/epac_params.h"
#include "epac/epac_adapt.h"

/* Tolerances, named by what they cover. */
#define TOL_ALPHA    2e-7f   /* hand-computed α̂ of O(1) after a few steps */
#define TOL_COEF     1e-7f   /* coefficients copied at init */
#define TOL_IDENTICAL 0.0f   /* same operations in the same order */

void setUp(void);
void tearDown(void);
void test_init(void);
void test_one_step_by_hand(void);
void test_one_step_from_nonzero_alpha_hat0(void);
void test_negative_rate_by_hand(void);
void test_zero_when_zhat_or_rho_zero(void);
void test_antiwindup_positive_limit(void);
void test_antiwindup_negative_limit(void);
void test_antiwindup_negative_zhat(void);
void test_no_limit_always_integrates(void);
void test_reset_restores_alpha_hat0_keeps_frozen_count(void);
void test_two_halves_equal_one_run(void);
void test_programmer_bugs_assert(void);
void test_light_mass(void);

static epac_config_f32_t cfg;
static epac_adapt_f32_t A;

void setUp(void)
{
    epac_config_default_f32(&cfg);
    epac_adapt_init_f32(&A, &cfg);
}

void tearDown(void)
{
}

static epac_adapt_in_f32_t make_in(float e_o, float vtilde, float zhat, float rho,
                                   int8_t sat_dir)
{
    epac_adapt_in_f32_t in = {
        .e_o_m_per_s = e_o,
        .vtilde_m_per_s = vtilde,
        .zhat_m = zhat,
        .rho_per_s = rho,
        .sat_dir = sat_dir,
    };
    return in;
}

void test_init(void)
{
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 0.1f, A.gamma);
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 1.0f, A.sigma1_over_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 0.0f, A.alpha_hat0);
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 0.0f, A.alpha_hat);
    TEST_ASSERT_EQUAL_UINT32(0u, A.frozen_count);
    /* σ1/m from another config: σ1 = 4, m = 2 -> 2 */
    cfg.model.sigma1_ns_per_m = 4.0f;
    cfg.model.mass_kg = 2.0f;
    cfg.gains.alpha_hat0 = 0.75f;
    epac_adapt_init_f32(&A, &cfg);
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 2.0f, A.sigma1_over_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 0.75f, A.alpha_hat);
}

void test_one_step_by_hand(void)
{
    /* e_o = 1, ṽ = 2, ẑ = 0.5, ρ = 4, dt = 0.01:
     *   rate = 0.1 (1 + 1 * 2) (0.5 * 4) = 0.1 * 3 * 2 = 0.6 1/s
     *   Δα̂ = 0.6 * 0.01 = 0.006 */
    const epac_adapt_in_f32_t in = make_in(1.0f, 2.0f, 0.5f, 4.0f, 0);
    epac_adapt_step_f32(&A, &in, 0.01f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.006f, A.alpha_hat);
    /* a second identical step adds the same: 0.012 */
    epac_adapt_step_f32(&A, &in, 0.01f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.012f, A.alpha_hat);
    TEST_ASSERT_EQUAL_UINT32(0u, A.frozen_count);
}

void test_one_step_from_nonzero_alpha_hat0(void)
{
    /* α̂0 = 0.5; e_o = 0.2, ṽ = -0.05, ẑ = 0.3, ρ = 2, dt = 1e-3:
     *   rate = 0.1 (0.2 - 0.05) (0.6) = 0.009 1/s, Δα̂ = 9e-6 -> 0.500009 */
    cfg.gains.alpha_hat0 = 0.5f;
    epac_adapt_init_f32(&A, &cfg);
    const epac_adapt_in_f32_t in = make_in(0.2f, -0.05f, 0.3f, 2.0f, 0);
    epac_adapt_step_f32(&A, &in, 1.0e-3f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.500009f, A.alpha_hat);
}

void test_negative_rate_by_hand(void)
{
    /* σ1/m = 2 (σ1 = 20): e_o = 0.5, ṽ = -1, ẑ = 0.25, ρ = 8, γ = 0.2, dt = 0.005
     *   rate = 0.2 (0.5 - 2) (2) = -0.6 1/s, Δα̂ = -0.003 */
    cfg.model.sigma1_ns_per_m = 20.0f;
    cfg.gains.gamma = 0.2f;
    epac_adapt_init_f32(&A, &cfg);
    const epac_adapt_in_f32_t in = make_in(0.5f, -1.0f, 0.25f, 8.0f, 0);
    epac_adapt_step_f32(&A, &in, 0.005f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, -0.003f, A.alpha_hat);
}

void test_zero_when_zhat_or_rho_zero(void)
{
    cfg.gains.alpha_hat0 = 0.25f;
    epac_adapt_init_f32(&A, &cfg);
    /* ẑ = 0: φ = ẑ ρ = 0, no change whatever e_o and ṽ are */
    epac_adapt_in_f32_t in = make_in(3.0f, -2.0f, 0.0f, 5.0f, 0);
    epac_adapt_step_f32(&A, &in, 0.01f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.25f, A.alpha_hat);
    /* ρ = 0 (v = 0) */
    in = make_in(3.0f, -2.0f, 0.7f, 0.0f, 0);
    epac_adapt_step_f32(&A, &in, 0.01f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.25f, A.alpha_hat);
    /* e_o + σ1 ṽ / m = 0: 1 + 1 * (-1) */
    in = make_in(1.0f, -1.0f, 0.7f, 3.0f, 0);
    epac_adapt_step_f32(&A, &in, 0.01f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.25f, A.alpha_hat);
    /* with a limit active, in either direction, the zero update is not
     * counted as frozen (there is nothing to hold back): for φ = 0 and for
     * φ != 0 of either sign with e_o + σ1 ṽ / m = 0 */
    const int8_t dirs[2] = {1, -1};
    const float zhats[3] = {0.0f, 0.7f, -0.7f};
    for (int d = 0; d < 2; d++) {
        for (int z = 0; z < 3; z++) {
            in = make_in(1.0f, -1.0f, zhats[z], 3.0f, dirs[d]);
            epac_adapt_step_f32(&A, &in, 0.01f);
            TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.25f, A.alpha_hat);
            TEST_ASSERT_EQUAL_UINT32(0u, A.frozen_count);
        }
    }
}

/* A light carriage (m = 0.05 kg, inside the range of m) is a valid config:
 * init takes it, with σ1/m = 200 1/s. */
void test_light_mass(void)
{
    cfg.model.mass_kg = 0.05f;
    epac_adapt_init_f32(&A, &cfg);
    TEST_ASSERT_FLOAT_WITHIN(200.0f * TOL_COEF, 200.0f, A.sigma1_over_m_per_s);
}

/* With ẑ = 0.5, ρ = 4 (φ = 2 > 0):
 *   e_o = +1, ṽ = +2: Δα̂ = +0.006, Δu = -σ1 φ Δα̂ = -0.12 N  (lowers u)
 *   e_o = -1, ṽ = -2: Δα̂ = -0.006, Δu = +0.12 N              (raises u) */
void test_antiwindup_positive_limit(void)
{
    /* clipped at +limit: raising u further is skipped and counted */
    epac_adapt_in_f32_t in = make_in(-1.0f, -2.0f, 0.5f, 4.0f, 1);
    epac_adapt_step_f32(&A, &in, 0.01f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, A.alpha_hat);
    TEST_ASSERT_EQUAL_UINT32(1u, A.frozen_count);
    epac_adapt_step_f32(&A, &in, 0.01f);
    TEST_ASSERT_EQUAL_UINT32(2u, A.frozen_count);
    /* lowering u (out of the limit) passes */
    in = make_in(1.0f, 2.0f, 0.5f, 4.0f, 1);
    epac_adapt_step_f32(&A, &in, 0.01f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.006f, A.alpha_hat);
    TEST_ASSERT_EQUAL_UINT32(2u, A.frozen_count);
}

void test_antiwindup_negative_limit(void)
{
    /* clipped at -limit: lowering u further is skipped and counted */
    epac_adapt_in_f32_t in = make_in(1.0f, 2.0f, 0.5f, 4.0f, -1);
    epac_adapt_step_f32(&A, &in, 0.01f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, A.alpha_hat);
    TEST_ASSERT_EQUAL_UINT32(1u, A.frozen_count);
    /* raising u (out of the limit) passes */
    in = make_in(-1.0f, -2.0f, 0.5f, 4.0f, -1);
    epac_adapt_step_f32(&A, &in, 0.01f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, -0.006f, A.alpha_hat);
    TEST_ASSERT_EQUAL_UINT32(1u, A.frozen_count);
}

void test_antiwindup_negative_zhat(void)
{
    /* ẑ = -0.5, ρ = 4 (φ = -2), e_o = 1, ṽ = 2: Δα̂ = 0.1 * 3 * (-2) * 0.01
     * = -0.006, Δu = -σ1 φ Δα̂ = -10 * (-2) * (-0.006) = -0.12 N (lowers u):
     * passes at +limit, frozen at -limit */
    const epac_adapt_in_f32_t up = make_in(1.0f, 2.0f, -0.5f, 4.0f, 1);
    epac_adapt_step_f32(&A, &up, 0.01f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, -0.006f, A.alpha_hat);
    TEST_ASSERT_EQUAL_UINT32(0u, A.frozen_count);
    const epac_adapt_in_f32_t down = make_in(1.0f, 2.0f, -0.5f, 4.0f, -1);
    epac_adapt_step_f32(&A, &down, 0.01f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, -0.006f, A.alpha_hat);
    TEST_ASSERT_EQUAL_UINT32(1u, A.frozen_count);
}

void test_no_limit_always_integrates(void)
{
    /* sat_dir = 0: both directions integrate, nothing is counted */
    epac_adapt_in_f32_t in = make_in(-1.0f, -2.0f, 0.5f, 4.0f, 0);
    epac_adapt_step_f32(&A, &in, 0.01f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, -0.006f, A.alpha_hat);
    in = make_in(1.0f, 2.0f, 0.5f, 4.0f, 0);
    epac_adapt_step_f32(&A, &in, 0.01f);
    epac_adapt_step_f32(&A, &in, 0.01f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.006f, A.alpha_hat);
    TEST_ASSERT_EQUAL_UINT32(0u, A.frozen_count);
}

void test_reset_restores_alpha_hat0_keeps_frozen_count(void)
{
    cfg.gains.alpha_hat0 = 0.3f;
    epac_adapt_init_f32(&A, &cfg);
    epac_adapt_in_f32_t in = make_in(1.0f, 2.0f, 0.5f, 4.0f, 0);
    epac_adapt_step_f32(&A, &in, 0.01f);                 /* 0.3 + 0.006 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.306f, A.alpha_hat);
    in.sat_dir = -1;                                    /* frozen once */
    epac_adapt_step_f32(&A, &in, 0.01f);
    TEST_ASSERT_EQUAL_UINT32(1u, A.frozen_count);
    epac_adapt_reset_f32(&A);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.3f, A.alpha_hat);
    TEST_ASSERT_EQUAL_UINT32(1u, A.frozen_count);
    /* tuning kept: the same step again gives the same result */
    in.sat_dir = 0;
    epac_adapt_step_f32(&A, &in, 0.01f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.306f, A.alpha_hat);
    /* init (not reset) clears the counter */
    epac_adapt_init_f32(&A, &cfg);
    TEST_ASSERT_EQUAL_UINT32(0u, A.frozen_count);
}

/* A deterministic input sequence that drives α̂ both ways and hits both
 * limits now and then. */
static epac_adapt_in_f32_t seq_in(int n)
{
    const float t = 0.01f * (float)n;
    const int8_t sat = (n % 7 == 3) ? (int8_t)1 : ((n % 11 == 5) ? (int8_t)-1 : (int8_t)0);
    return make_in(0.5f * sinf(3.0f * t), 0.8f * cosf(2.0f * t),
                   0.4f * sinf(1.3f * t + 0.2f), 2.0f + sinf(0.7f * t), sat);
}

void test_two_halves_equal_one_run(void)
{
    enum { N = 400 };
    const float dt = 1.0e-3f;
    epac_adapt_f32_t one;
    epac_adapt_init_f32(&one, &cfg);
    for (int n = 0; n < N; n++) {
        const epac_adapt_in_f32_t in = seq_in(n);
        epac_adapt_step_f32(&one, &in, dt);
    }
    /* A (the fixture) in two halves, with an unrelated instance stepped in
     * between (no hidden shared state) */
    for (int n = 0; n < N / 2; n++) {
        const epac_adapt_in_f32_t in = seq_in(n);
        epac_adapt_step_f32(&A, &in, dt);
    }
    epac_adapt_f32_t other;
    epac_adapt_init_f32(&other, &cfg);
    for (int n = 0; n < 50; n++) {
        const epac_adapt_in_f32_t in = make_in(5.0f, 5.0f, 1.0f, 10.0f, 1);
        epac_adapt_step_f32(&other, &in, dt);
    }
    for (int n = N / 2; n < N; n++) {
        const epac_adapt_in_f32_t in = seq_in(n);
        epac_adapt_step_f32(&A, &in, dt);
    }
    /* the run must have moved α̂ and frozen some steps, or the comparison
     * would prove nothing */
    TEST_ASSERT_TRUE(fabsf(one.alpha_hat) > 1.0e-5f);
    TEST_ASSERT_GREATER_THAN_INT(0, (int)one.frozen_count);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, one.alpha_hat, A.alpha_hat);
    TEST_ASSERT_EQUAL_UINT32(one.frozen_count, A.frozen_count);
}

#define ADAPT_C "firmware/src/epac_adapt_f32.c"

/* Programmer bugs trip EPAC_ASSERT: a NULL instance, config or input, and a
 * mass that is not > 0 (σ1/m would be inf or of the wrong sign). */
void test_programmer_bugs_assert(void)
{
    const epac_adapt_in_f32_t in = {0};
    EXPECT_EPAC_ASSERT(ADAPT_C, epac_adapt_init_f32(NULL, &cfg));
    EXPECT_EPAC_ASSERT(ADAPT_C, epac_adapt_init_f32(&A, NULL));
    cfg.model.mass_kg = 0.0f;
    EXPECT_EPAC_ASSERT(ADAPT_C, epac_adapt_init_f32(&A, &cfg));
    cfg.model.mass_kg = -1.0f;
    EXPECT_EPAC_ASSERT(ADAPT_C, epac_adapt_init_f32(&A, &cfg));
    EXPECT_EPAC_ASSERT(ADAPT_C, epac_adapt_reset_f32(NULL));
    EXPECT_EPAC_ASSERT(ADAPT_C, epac_adapt_step_f32(NULL, &in, 1.0e-3f));
    EXPECT_EPAC_ASSERT(ADAPT_C, epac_adapt_step_f32(&A, NULL, 1.0e-3f));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_init);
    RUN_TEST(test_one_step_by_hand);
    RUN_TEST(test_one_step_from_nonzero_alpha_hat0);
    RUN_TEST(test_negative_rate_by_hand);
    RUN_TEST(test_zero_when_zhat_or_rho_zero);
    RUN_TEST(test_antiwindup_positive_limit);
    RUN_TEST(test_antiwindup_negative_limit);
    RUN_TEST(test_antiwindup_negative_zhat);
    RUN_TEST(test_no_limit_always_integrates);
    RUN_TEST(test_reset_restores_alpha_hat0_keeps_frozen_count);
    RUN_TEST(test_two_halves_equal_one_run);
    RUN_TEST(test_programmer_bugs_assert);
    RUN_TEST(test_light_mass);
    return UNITY_END();
}
