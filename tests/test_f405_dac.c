/*
 * test_f405_dac.c - force to DAC code (hal/stm32f405/f405_dac.c): the
 * scaling and offset, the zero-force code, the clip at the force limit,
 * inverting stages, refusals, and the inverse used for telemetry.
 */
#include "unity.h"

#include <math.h>
#include <stdint.h>

#include "stm32f405/f405_dac.h"

#define TOL_N 0.5f     /* one DAC code is 0.4 N with the config below */

void setUp(void);
void tearDown(void);
void test_validation(void);
void test_zero_and_scale(void);
void test_clip_at_force_limit(void);
void test_inverting_stage(void);
void test_non_finite_force(void);
void test_inverse(void);

static f405_dac_t D;
/* 3.3 V DAC, zero at 1.65 V, 1.65 V for 2000 N */
static const f405_dac_config_t cfg = {
    .vref_v = 3.3f, .zero_v = 1.65f, .v_per_n = 1.65f / 2000.0f, .force_limit_n = 2000.0f,
};

void setUp(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK, f405_dac_init(&D, &cfg));
}

void tearDown(void)
{
}

void test_validation(void)
{
    f405_dac_t S;
    f405_dac_config_t c = cfg;
    c.force_limit_n = 2100.0f;        /* +2100 N would need 3.38 V */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, f405_dac_init(&S, &c));
    c = cfg;
    c.v_per_n = 0.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, f405_dac_init(&S, &c));
    c = cfg;
    c.vref_v = NAN;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, f405_dac_init(&S, &c));
    c = cfg;
    c.force_limit_n = 0.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, f405_dac_init(&S, &c));
    c = cfg;
    c.zero_v = 0.5f;                  /* -2000 N would need -1.15 V */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, f405_dac_init(&S, &c));
}

void test_zero_and_scale(void)
{
    uint16_t code = 0u;
    bool clipped = true;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, f405_dac_code(&D, 0.0f, &code, &clipped));
    /* 4095 / 2 = 2047.5: either neighbour, as float rounding falls */
    TEST_ASSERT_TRUE(code == 2047u || code == 2048u);
    TEST_ASSERT_EQUAL_UINT16(D.zero_code, code);
    TEST_ASSERT_FALSE(clipped);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, f405_dac_code(&D, 2000.0f, &code, &clipped));
    TEST_ASSERT_EQUAL_UINT16(4095u, code);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, f405_dac_code(&D, -2000.0f, &code, &clipped));
    TEST_ASSERT_EQUAL_UINT16(0u, code);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, f405_dac_code(&D, 1000.0f, &code, &clipped));
    TEST_ASSERT_TRUE(code == 3071u || code == 3072u);   /* 2047.5 + 1023.75 */
    TEST_ASSERT_FALSE(clipped);
}

void test_clip_at_force_limit(void)
{
    uint16_t code = 0u;
    bool clipped = false;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, f405_dac_code(&D, 1e6f, &code, &clipped));
    TEST_ASSERT_EQUAL_UINT16(4095u, code);
    TEST_ASSERT_TRUE(clipped);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, f405_dac_code(&D, -19946.0f, &code, &clipped));
    TEST_ASSERT_EQUAL_UINT16(0u, code);
    TEST_ASSERT_TRUE(clipped);
}

void test_inverting_stage(void)
{
    f405_dac_t S;
    f405_dac_config_t c = cfg;
    c.v_per_n = -cfg.v_per_n;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, f405_dac_init(&S, &c));
    uint16_t code = 0u;
    bool clipped = false;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, f405_dac_code(&S, 2000.0f, &code, &clipped));
    TEST_ASSERT_EQUAL_UINT16(0u, code);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, f405_dac_code(&S, -2000.0f, &code, &clipped));
    TEST_ASSERT_EQUAL_UINT16(4095u, code);
}

void test_non_finite_force(void)
{
    uint16_t code = 0u;
    bool clipped = false;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_ACTUATOR, f405_dac_code(&D, NAN, &code, &clipped));
    TEST_ASSERT_EQUAL_UINT16(D.zero_code, code);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_ACTUATOR, f405_dac_code(&D, -INFINITY, &code, &clipped));
    TEST_ASSERT_EQUAL_UINT16(D.zero_code, code);
}

void test_inverse(void)
{
    for (int f = -2000; f <= 2000; f += 125) {
        uint16_t code = 0u;
        bool clipped = false;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, f405_dac_code(&D, (float)f, &code, &clipped));
        TEST_ASSERT_FLOAT_WITHIN(TOL_N, (float)f, f405_dac_force_of_code(&D, code));
    }
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_validation);
    RUN_TEST(test_zero_and_scale);
    RUN_TEST(test_clip_at_force_limit);
    RUN_TEST(test_inverting_stage);
    RUN_TEST(test_non_finite_force);
    RUN_TEST(test_inverse);
    return UNITY_END();
}
