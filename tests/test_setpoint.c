/*
 * test_setpoint.c - the set-point in use (firmware/src/epac_setpoint_f32.c,
 * epac_setpoint.h): the hold of a lone set-point, the velocity clamp, the
 * slew at a_max and its reported rate, a start from the measured velocity,
 * the stop ramp.  dt = 1 ms, v_max = 2 m/s, a_max = 20 m/s^2 (a flashed
 * drive's defaults) unless a test says otherwise.
 */
#include "unity.h"

#include <math.h>
#include <stdint.h>

#include "epac/epac_setpoint.h"

void setUp(void);
void tearDown(void);
void test_a_lone_set_point_is_held_then_kept(void);
void test_the_set_point_is_clamped_at_v_max(void);
void test_the_slew_is_a_max_dt_per_period(void);
void test_the_slew_reports_a_max_at_a_large_velocity(void);
void test_a_start_forgets_the_old_target(void);
void test_a_stop_ramp_reaches_zero_at_its_rate(void);

#define TOL_EXACT 0.0f
#define TOL_V 1.0e-6f

static epac_setpoint_f32_t sp;
static const epac_setpoint_config_t CFG = {.dt_s = 1.0e-3f, .v_max_m_per_s = 2.0f,
                                           .a_max_m_per_s2 = 20.0f};

void setUp(void)
{
    epac_setpoint_init_f32(&sp, &CFG);
}

void tearDown(void)
{
}

/* 0.5 m/s with 1 m/s^2, no limit reached (a_max off): the hold extends it
 * for 0.1 s (to 0.6 m/s), then v_d stays there with v̇_d = 0. */
void test_a_lone_set_point_is_held_then_kept(void)
{
    const epac_setpoint_config_t c = {.dt_s = 1.0e-3f, .v_max_m_per_s = 2.0f,
                                      .a_max_m_per_s2 = 0.0f};
    epac_setpoint_init_f32(&sp, &c);
    epac_setpoint_set_f32(&sp, 0.5f, 1.0f);
    epac_setpoint_step_f32(&sp);
    TEST_ASSERT_FLOAT_WITHIN(TOL_V, 0.5f, sp.vd_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 1.0f, sp.ad_m_per_s2);
    for (int n = 1; n <= 100; n++) {
        epac_setpoint_step_f32(&sp);
    }
    TEST_ASSERT_FLOAT_WITHIN(1.0e-5f, 0.6f, sp.vd_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 1.0f, sp.ad_m_per_s2);
    epac_setpoint_step_f32(&sp);
    TEST_ASSERT_FLOAT_WITHIN(1.0e-5f, 0.6f, sp.vd_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, sp.ad_m_per_s2);
    TEST_ASSERT_TRUE((sp.limited & EPAC_SP_HOLD_ENDED) != 0u);
}

/* A hold that would run past v_max stops at it, with no feed-forward
 * further out. */
void test_the_set_point_is_clamped_at_v_max(void)
{
    const epac_setpoint_config_t c = {.dt_s = 1.0e-3f, .v_max_m_per_s = 2.0f,
                                      .a_max_m_per_s2 = 0.0f};
    epac_setpoint_init_f32(&sp, &c);
    epac_setpoint_set_f32(&sp, 1.95f, 100.0f);
    for (int n = 0; n < 200; n++) {
        epac_setpoint_step_f32(&sp);
        TEST_ASSERT_TRUE(fabsf(sp.vd_m_per_s) <= 2.0f);
    }
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 2.0f, sp.vd_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, sp.ad_m_per_s2);
}

/* A step of the set-point from 0 to 1 m/s is slewed at a_max dt = 0.02 m/s
 * per period, reported as v̇_d = a_max, and meets 1 m/s after 50 periods. */
void test_the_slew_is_a_max_dt_per_period(void)
{
    epac_setpoint_set_f32(&sp, 1.0f, 0.0f);
    for (int n = 1; n <= 49; n++) {
        epac_setpoint_step_f32(&sp);
        TEST_ASSERT_FLOAT_WITHIN(1.0e-5f, 0.02f * (float)n, sp.vd_m_per_s);
        TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 20.0f, sp.ad_m_per_s2);
        TEST_ASSERT_TRUE((sp.limited & EPAC_SP_LIMITED_A) != 0u);
    }
    epac_setpoint_step_f32(&sp);
    epac_setpoint_step_f32(&sp);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 1.0f, sp.vd_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, sp.ad_m_per_s2);
}

/* Found by fuzz_drive: at |v_d| ~ 1574 m/s (no v_max) the rate reported
 * for a slewed step was (slewed - prev) / dt, off by the floats' rounding
 * (20.0195 against a_max = 20).  It is the slew's own rate, exactly. */
void test_the_slew_reports_a_max_at_a_large_velocity(void)
{
    const epac_setpoint_config_t c = {.dt_s = 1.0e-3f, .v_max_m_per_s = 0.0f,
                                      .a_max_m_per_s2 = 20.0f};
    epac_setpoint_init_f32(&sp, &c);
    epac_setpoint_start_f32(&sp, -1574.1f);
    epac_setpoint_set_f32(&sp, 0.0f, 0.0f);
    for (int n = 0; n < 100; n++) {
        const float prev = sp.vd_m_per_s;
        epac_setpoint_step_f32(&sp);
        TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 20.0f, sp.ad_m_per_s2);
        TEST_ASSERT_TRUE(sp.vd_m_per_s > prev && sp.vd_m_per_s - prev <= 0.0202f);
    }
    epac_setpoint_set_f32(&sp, -3000.0f, 0.0f);
    epac_setpoint_step_f32(&sp);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, -20.0f, sp.ad_m_per_s2);
}

/* A start puts the set-point in use at the measured velocity with v̇_d = 0
 * and forgets the old target: the next step stays there. */
void test_a_start_forgets_the_old_target(void)
{
    epac_setpoint_set_f32(&sp, 1.5f, 5.0f);
    epac_setpoint_step_f32(&sp);
    epac_setpoint_start_f32(&sp, 0.3f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.3f, sp.vd_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, sp.ad_m_per_s2);
    epac_setpoint_step_f32(&sp);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.3f, sp.vd_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, sp.ad_m_per_s2);
}

/* A stop ramp from 1 m/s at 10 m/s^2 reaches 0 in 100 periods, never
 * beyond it, and ignores set-points meanwhile. */
void test_a_stop_ramp_reaches_zero_at_its_rate(void)
{
    epac_setpoint_start_f32(&sp, 1.0f);
    epac_setpoint_stop_f32(&sp, 1.0f, 10.0f);
    int n = 0;
    while (!epac_setpoint_ramp_done(&sp) && n < 1000) {
        epac_setpoint_set_f32(&sp, 2.0f, 0.0f);   /* ignored while stopping */
        epac_setpoint_step_f32(&sp);
        TEST_ASSERT_TRUE(sp.vd_m_per_s >= 0.0f && sp.vd_m_per_s <= 1.0f);
        n++;
    }
    TEST_ASSERT_TRUE(n >= 99 && n <= 101);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, sp.vd_m_per_s);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_a_lone_set_point_is_held_then_kept);
    RUN_TEST(test_the_set_point_is_clamped_at_v_max);
    RUN_TEST(test_the_slew_is_a_max_dt_per_period);
    RUN_TEST(test_the_slew_reports_a_max_at_a_large_velocity);
    RUN_TEST(test_a_start_forgets_the_old_target);
    RUN_TEST(test_a_stop_ramp_reaches_zero_at_its_rate);
    return UNITY_END();
}
