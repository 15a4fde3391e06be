/*
 * test_f405_encoder.c - the board's counts-to-velocity logic
 * (hal/stm32f405/f405_encoder.c): velocity from counts, wrap of the 32-bit
 * counter, the implausible-jump fault, the stall rule (an encoder that stops
 * counting while the amplifier pushes) with the tolerated reversal period,
 * and how the stall combines with the drive's 5-period rule.
 */
#include "unity.h"

#include <math.h>
#include <stdint.h>

#include "epac/epac_drive.h"
#include "stm32f405/f405_encoder.h"

#define TOL_V 1e-6f   /* velocities of O(1..10) m/s from float products */

void setUp(void);
void tearDown(void);
void test_config_validation(void);
void test_first_read_is_base(void);
void test_velocity_from_counts(void);
void test_wrap_is_safe(void);
void test_jump_is_sensor_fault_and_rebases(void);
void test_reversal_period_tolerated(void);
void test_stall_while_pushing_faults_within_drive_rule(void);
void test_stall_latched_despite_zero_force(void);
void test_no_stall_when_disabled_or_weak(void);
void test_stall_cleared_by_motion(void);

static f405_enc_t E;
static f405_enc_config_t cfg;

void setUp(void)
{
    cfg = (f405_enc_config_t){
        .resolution_m = 1e-6f, .dt_s = 1e-3f, .v_max_m_per_s = 20.0f,
        .push_force_n = 400.0f, .stall_periods = 1u,
    };
    TEST_ASSERT_EQUAL_INT(EPAC_OK, f405_enc_init(&E, &cfg));
}

void tearDown(void)
{
}

static epac_status_t step(uint32_t count, float force, bool en, float *v)
{
    return f405_enc_step(&E, count, force, en, v);
}

void test_config_validation(void)
{
    f405_enc_t S;
    f405_enc_config_t c = cfg;
    c.resolution_m = 0.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, f405_enc_init(&S, &c));
    c = cfg;
    c.dt_s = NAN;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, f405_enc_init(&S, &c));
    c = cfg;
    c.v_max_m_per_s = -1.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, f405_enc_init(&S, &c));
    c = cfg;
    c.push_force_n = -1.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, f405_enc_init(&S, &c));
    c = cfg;
    c.stall_periods = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, f405_enc_init(&S, &c));
    c = cfg;
    c.resolution_m = 1e-12f;     /* 2e7 m/s... 2e10 counts per period: too many */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, f405_enc_init(&S, &c));
    c = cfg;
    c.v_max_m_per_s = 1e-5f;     /* less than one count per period */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, f405_enc_init(&S, &c));
}

void test_first_read_is_base(void)
{
    float v = 99.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(123456u, 0.0f, false, &v));
    TEST_ASSERT_FLOAT_WITHIN(TOL_V, 0.0f, v);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(123456u + 1000u, 0.0f, false, &v));
    TEST_ASSERT_FLOAT_WITHIN(TOL_V, 1.0f, v);    /* 1000 counts x 1 um / 1 ms */
    f405_enc_reset(&E);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(5u, 0.0f, false, &v));   /* base again */
    TEST_ASSERT_FLOAT_WITHIN(TOL_V, 0.0f, v);
}

void test_velocity_from_counts(void)
{
    float v = 0.0f;
    (void)step(0u, 0.0f, true, &v);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(10000u, 0.0f, true, &v));
    TEST_ASSERT_FLOAT_WITHIN(TOL_V, 10.0f, v);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(10000u - 2500u, 0.0f, true, &v));
    TEST_ASSERT_FLOAT_WITHIN(TOL_V, -2.5f, v);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(10000u - 2500u + 1u, 0.0f, true, &v));
    TEST_ASSERT_FLOAT_WITHIN(TOL_V, 1e-3f, v);   /* one count: the resolution */
}

void test_wrap_is_safe(void)
{
    float v = 0.0f;
    (void)step(0xFFFFFF00u, 0.0f, true, &v);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0x00000100u, 0.0f, true, &v));   /* +512 across 2^32 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_V, 0.512f, v);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0xFFFFFF00u, 0.0f, true, &v));   /* -512 back */
    TEST_ASSERT_FLOAT_WITHIN(TOL_V, -0.512f, v);
    (void)step(0x7FFFFFF0u, 0.0f, true, &v);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(0x80000010u, 0.0f, true, &v));   /* across 2^31 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_V, 0.032f, v);
}

void test_jump_is_sensor_fault_and_rebases(void)
{
    float v = 1.0f;
    (void)step(1000u, 0.0f, true, &v);
    /* 20 m/s x 1 ms / 1 um = 20 000 counts is the limit */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1000u + 20000u, 0.0f, true, &v));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_SENSOR, step(1000u + 20000u + 20002u, 0.0f, true, &v));
    TEST_ASSERT_FLOAT_WITHIN(TOL_V, 0.0f, v);
    TEST_ASSERT_EQUAL_UINT32(1u, E.jumps);
    /* re-based: the next small step is measured from the jumped-to count */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(1000u + 20000u + 20002u + 100u, 0.0f, true, &v));
    TEST_ASSERT_FLOAT_WITHIN(TOL_V, 0.1f, v);
    /* a counter reset to 0 (from ~41 000) is a backwards jump */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_SENSOR, step(0u, 0.0f, true, &v));
    TEST_ASSERT_EQUAL_UINT32(2u, E.jumps);
}

void test_reversal_period_tolerated(void)
{
    float v = 0.0f;
    (void)step(500u, 1000.0f, true, &v);
    /* one zero-count period under a large force: a velocity reversal */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(500u, 1000.0f, true, &v));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(520u, 1000.0f, true, &v));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(520u, 1000.0f, true, &v));
    TEST_ASSERT_EQUAL_UINT32(0u, E.stall_errors);
}

void test_stall_while_pushing_faults_within_drive_rule(void)
{
    /* the drive's rule: EPAC_SENSOR_FAULT_TICKS consecutive sensor errors.
     * A dead encoder under 1000 N: period 1 tolerated, then errors. */
    float v = 0.0f;
    (void)step(42u, 1000.0f, true, &v);
    uint32_t run = 0u;
    uint32_t fault_period = 0u;
    float force = 1000.0f;
    for (uint32_t p = 1u; p <= 20u && fault_period == 0u; p++) {
        const epac_status_t st = step(42u, force, true, &v);
        if (st == EPAC_ERR_SENSOR) {
            force = 0.0f;          /* what the application then commands */
            if (++run >= EPAC_SENSOR_FAULT_TICKS) {
                fault_period = p;
            }
        } else {
            run = 0u;
        }
    }
    TEST_ASSERT_EQUAL_UINT32(1u + EPAC_SENSOR_FAULT_TICKS, fault_period);
}

void test_stall_latched_despite_zero_force(void)
{
    float v = 0.0f;
    (void)step(7u, 500.0f, true, &v);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(7u, 500.0f, true, &v));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_SENSOR, step(7u, 500.0f, true, &v));
    for (int i = 0; i < 10; i++) {
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_SENSOR, step(7u, 0.0f, true, &v));
    }
    TEST_ASSERT_EQUAL_UINT32(11u, E.stall_errors);
}

void test_no_stall_when_disabled_or_weak(void)
{
    float v = 0.0f;
    (void)step(9u, 0.0f, true, &v);
    for (int i = 0; i < 20; i++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(9u, 399.0f, true, &v));   /* below push */
    }
    for (int i = 0; i < 20; i++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(9u, 1000.0f, false, &v));  /* amplifier off */
    }
    /* push_force_n = 0 turns the check off */
    cfg.push_force_n = 0.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, f405_enc_init(&E, &cfg));
    (void)step(9u, 0.0f, true, &v);
    for (int i = 0; i < 20; i++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, step(9u, 1e6f, true, &v));
    }
    TEST_ASSERT_EQUAL_UINT32(0u, E.stall_errors);
}

void test_stall_cleared_by_motion(void)
{
    float v = 0.0f;
    (void)step(7u, 500.0f, true, &v);
    (void)step(7u, 500.0f, true, &v);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_SENSOR, step(7u, 500.0f, true, &v));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(8u, 0.0f, true, &v));       /* it moved */
    TEST_ASSERT_FLOAT_WITHIN(TOL_V, 1e-3f, v);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(8u, 500.0f, true, &v));     /* tolerated again */
    /* disabling clears a latched stall */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_SENSOR, step(8u, 500.0f, true, &v));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(8u, 0.0f, false, &v));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, step(8u, 0.0f, true, &v));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_config_validation);
    RUN_TEST(test_first_read_is_base);
    RUN_TEST(test_velocity_from_counts);
    RUN_TEST(test_wrap_is_safe);
    RUN_TEST(test_jump_is_sensor_fault_and_rebases);
    RUN_TEST(test_reversal_period_tolerated);
    RUN_TEST(test_stall_while_pushing_faults_within_drive_rule);
    RUN_TEST(test_stall_latched_despite_zero_force);
    RUN_TEST(test_no_stall_when_disabled_or_weak);
    RUN_TEST(test_stall_cleared_by_motion);
    return UNITY_END();
}
