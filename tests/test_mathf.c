/*
 * test_mathf.c - firmware/src/epac_mathf.c: epac_expf against double exp
 * (the stated relative bound on a dense grid over the whole normal range,
 * around 0 float by float, and the edges), epac_fminf / epac_roundf
 * against the C library's fminf / roundf, special values included, and
 * epac_towardf by hand.
 */
#include "unity.h"

#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "epac/epac_mathf.h"

/* Tolerances, named by what they cover. */
#define TOL_EXACT 0.0f            /* results that must be bit-exact */
#define UNDERFLOW_ABS 1.2e-38     /* |exp| below the smallest normal float */

void setUp(void);
void tearDown(void);
void test_expf_bound_dense_grid(void);
void test_expf_bound_every_float_near_zero(void);
void test_expf_stribeck_range(void);
void test_expf_exact_and_special_values(void);
void test_expf_edges(void);
void test_fminf_matches_libm(void);
void test_roundf_matches_libm(void);
void test_towardf_moves_by_at_most_its_step(void);

void setUp(void)
{
}

void tearDown(void)
{
}

static double rel_err(float got, float x)
{
    const double want = exp((double)x);
    return fabs((double)got - want) / want;
}

/* Worst relative error over n points evenly spread over [lo, hi]. */
static double worst_on_grid(float lo, float hi, uint32_t n, float *x_worst)
{
    double worst = 0.0;
    for (uint32_t i = 0; i <= n; i++) {
        const float x = lo + (hi - lo) * (float)((double)i / (double)n);
        const double e = rel_err(epac_expf(x), x);
        if (e > worst) {
            worst = e;
            *x_worst = x;
        }
    }
    return worst;
}

void test_expf_bound_dense_grid(void)
{
    float xw = 0.0f;
    const double worst = worst_on_grid(EPAC_EXPF_X_MIN, EPAC_EXPF_X_MAX, 4000000u, &xw);
    TEST_ASSERT_TRUE_MESSAGE(worst <= (double)EPAC_EXPF_REL_ERR, "relative error above the bound");
    /* the bound is not vacuous: the method is within a few ulp, not exact */
    TEST_ASSERT_TRUE(worst > 1e-8);
}

void test_expf_bound_every_float_near_zero(void)
{
    /* every float in [-1, 1]: about 2 x 1.07e9 would be too slow; every float
     * in [0.25, 0.5] and [-0.5, -0.25] (2 x 2^23) covers the whole range of
     * the reduced argument r near its ends, where truncation is largest */
    double worst = 0.0;
    for (int sign = -1; sign <= 1; sign += 2) {
        float x = 0.25f;
        while (x <= 0.5f) {
            const float xs = (sign < 0) ? -x : x;
            const double e = rel_err(epac_expf(xs), xs);
            worst = (e > worst) ? e : worst;
            x = nextafterf(x, 1.0f);
        }
    }
    TEST_ASSERT_TRUE(worst <= (double)EPAC_EXPF_REL_ERR);
}

void test_expf_stribeck_range(void)
{
    /* eq. (23) with the paper's v_s = 1e-3 m/s: exp(-(v/v_s)^2) for
     * v in [0, 10 v_s]; the force error is (f_M - f_m) x rel x exp(..) */
    double worst_force_n = 0.0;
    for (int i = 0; i <= 200000; i++) {
        const float r = (float)i * 5e-5f;
        const float got = 50.0f + 150.0f * epac_expf(-(r * r));
        const double want = 50.0 + 150.0 * exp(-((double)r * (double)r));
        const double e = fabs((double)got - want);
        worst_force_n = (e > worst_force_n) ? e : worst_force_n;
    }
    /* 150 N x 2e-7 plus the float rounding of the sum (ulp(200) = 1.5e-5) */
    TEST_ASSERT_DOUBLE_WITHIN(6e-5, 0.0, worst_force_n);
}

void test_expf_exact_and_special_values(void)
{
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 1.0f, epac_expf(0.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 1.0f, epac_expf(-0.0f));
    TEST_ASSERT_TRUE(epac_expf(-INFINITY) == 0.0f);
    TEST_ASSERT_TRUE(isinf(epac_expf(INFINITY)) && epac_expf(INFINITY) > 0.0f);
    TEST_ASSERT_TRUE(isnan(epac_expf(NAN)));
    TEST_ASSERT_TRUE(epac_expf(-1e30f) == 0.0f);
    TEST_ASSERT_TRUE(isinf(epac_expf(1e30f)));
    /* the Stribeck argument at 10 m/s with v_s = 1e-3: -(1e4)^2 */
    TEST_ASSERT_TRUE(epac_expf(-1e8f) == 0.0f);
}

void test_expf_edges(void)
{
    /* just inside both ends: normal, finite and within the bound */
    const float lo = EPAC_EXPF_X_MIN;
    const float hi = EPAC_EXPF_X_MAX;
    TEST_ASSERT_TRUE(epac_expf(lo) >= 1.17549435e-38f);
    TEST_ASSERT_TRUE(rel_err(epac_expf(lo), lo) <= (double)EPAC_EXPF_REL_ERR);
    TEST_ASSERT_TRUE(isfinite(epac_expf(hi)));
    TEST_ASSERT_TRUE(rel_err(epac_expf(hi), hi) <= (double)EPAC_EXPF_REL_ERR);
    /* just outside: 0 (the true value is below the smallest normal) and Inf */
    const float below = nextafterf(lo, -INFINITY);
    TEST_ASSERT_TRUE(epac_expf(below) == 0.0f);
    TEST_ASSERT_TRUE(exp((double)below) < UNDERFLOW_ABS);
    TEST_ASSERT_TRUE(isinf(epac_expf(nextafterf(hi, INFINITY))));
    /* n = 128 (x > 127.5 ln 2), the split scale path */
    const float x128 = 88.5f;
    TEST_ASSERT_TRUE(rel_err(epac_expf(x128), x128) <= (double)EPAC_EXPF_REL_ERR);
}

static bool same_float(float a, float b)
{
    uint32_t ua;
    uint32_t ub;
    memcpy(&ua, &a, sizeof(ua));
    memcpy(&ub, &b, sizeof(ub));
    return ua == ub || (isnan(a) && isnan(b));
}

static const float specials[] = {
    0.0f, -0.0f, 0.5f, -0.5f, 1.5f, -1.5f, 2.5f, -2.5f, 0.49999997f, -0.49999997f,
    0.50000006f, 1e-40f, -1e-40f, 3.7f, -3.7f, 8388607.5f, -8388607.5f, 8388608.0f,
    16777217.0f, 1e30f, -1e30f, INFINITY, -INFINITY, NAN, 0.1f, 100.0f, -7.0f,
};

void test_fminf_matches_libm(void)
{
    const size_t n = sizeof(specials) / sizeof(specials[0]);
    for (size_t i = 0; i < n; i++) {
        for (size_t j = 0; j < n; j++) {
            const float a = specials[i];
            const float b = specials[j];
            const float got = epac_fminf(a, b);
            const float want = fminf(a, b);
            if (a == 0.0f && b == 0.0f) {
                TEST_ASSERT_TRUE(got == 0.0f);   /* sign of zero unspecified */
            } else {
                TEST_ASSERT_TRUE_MESSAGE(same_float(got, want), "fminf differs");
            }
        }
    }
    /* the use in the control tick: fminf(age * dt, 0.1) */
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.05f, epac_fminf(0.05f, 0.1f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.1f, epac_fminf(3.0f, 0.1f));
}

void test_roundf_matches_libm(void)
{
    const size_t n = sizeof(specials) / sizeof(specials[0]);
    for (size_t i = 0; i < n; i++) {
        TEST_ASSERT_TRUE_MESSAGE(same_float(epac_roundf(specials[i]), roundf(specials[i])),
                                 "roundf differs on a special value");
    }
    /* a sweep through the halves and their neighbours */
    for (int k = -20000; k <= 20000; k++) {
        const float h = (float)k * 0.5f;
        const float xs[3] = { nextafterf(h, -INFINITY), h, nextafterf(h, INFINITY) };
        for (int m = 0; m < 3; m++) {
            TEST_ASSERT_TRUE_MESSAGE(same_float(epac_roundf(xs[m]), roundf(xs[m])),
                                     "roundf differs near a half");
        }
    }
}

/* epac_towardf: a step up or down, never past the target, the target
 * itself within a step or with a step of 0 only when already there. */
void test_towardf_moves_by_at_most_its_step(void)
{
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 1.5f, epac_towardf(1.0f, 3.0f, 0.5f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.5f, epac_towardf(1.0f, -3.0f, 0.5f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 3.0f, epac_towardf(2.8f, 3.0f, 0.5f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, -3.0f, epac_towardf(-2.8f, -3.0f, 0.5f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 1.0f, epac_towardf(1.0f, 3.0f, 0.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 3.0f, epac_towardf(3.0f, 3.0f, 0.0f));
    float x = 0.0f;
    for (int k = 0; k < 30; k++) {
        const float next = epac_towardf(x, 1.0f, 0.1f);
        TEST_ASSERT_TRUE(next >= x && next <= 1.0f && next - x <= 0.1f + 1e-7f);
        x = next;
    }
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 1.0f, x);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_expf_bound_dense_grid);
    RUN_TEST(test_expf_bound_every_float_near_zero);
    RUN_TEST(test_expf_stribeck_range);
    RUN_TEST(test_expf_exact_and_special_values);
    RUN_TEST(test_expf_edges);
    RUN_TEST(test_fminf_matches_libm);
    RUN_TEST(test_roundf_matches_libm);
    RUN_TEST(test_towardf_moves_by_at_most_its_step);
    return UNITY_END();
}
