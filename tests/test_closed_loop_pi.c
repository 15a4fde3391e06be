/*
 * test_closed_loop_pi.c - the PI mode's whole loop (firmware float32
 * through the SIL port against the double-precision plant, the paper's
 * scenarios at 1 kHz): bounds measured on this loop with margin, the
 * integral's worth (the PI against the none mode, the same law with
 * k_i = 0), a mean-velocity encoder with noise, and the force limit's
 * anti-windup.
 */
#include <math.h>
#include <stdio.h>
#include "unity.h"
#include "closed_loop_run.h"
#include "sil_run.h"

void setUp(void);
void tearDown(void);
void test_sine_default_ki(void);
void test_sine_high_ki(void);
void test_pi_beats_none_on_the_sine(void);
void test_square_settles(void);
void test_encoder_and_noise(void);
void test_force_limit_does_not_wind_up(void);

static sil_run_config_t rc;

void setUp(void)
{
    cl_config_paper(&rc, EPAC_MODE_PI);
}

void tearDown(void)
{
}

static void show(const char *what, const sil_run_result_t *r)
{
    printf("  %-26s rms %.6f  max %.6f  max|u| %.1f N\n", what, r->metrics.rms_err_m_per_s,
           r->metrics.max_abs_err_m_per_s, r->metrics.max_abs_u_n);
}

/* The default k_i (9794 1/s^2, the 45° rule): 0.0123 m/s measured. */
void test_sine_default_ki(void)
{
    sil_run_result_t r;
    cl_run(&rc, "sine", &r);
    show("sine, default ki", &r);
    TEST_ASSERT_TRUE(r.metrics.rms_err_m_per_s <= 0.015);
    TEST_ASSERT_TRUE(r.metrics.max_abs_err_m_per_s <= 0.04);
}

/* k_i = 1.6e5 1/s^2: 0.00102 m/s measured. */
void test_sine_high_ki(void)
{
    sil_run_result_t r;
    rc.fw.gains.ki_per_s2 = 1.6e5f;
    cl_run(&rc, "sine", &r);
    show("sine, ki 1.6e5", &r);
    TEST_ASSERT_TRUE(r.metrics.rms_err_m_per_s <= 0.0015);
}

void test_pi_beats_none_on_the_sine(void)
{
    sil_run_result_t pi;
    sil_run_result_t none;
    cl_run(&rc, "sine", &pi);
    cl_config_paper(&rc, EPAC_MODE_NONE);
    cl_run(&rc, "sine", &none);
    show("sine, none", &none);
    TEST_ASSERT_TRUE(pi.metrics.rms_err_m_per_s < 0.25 * none.metrics.rms_err_m_per_s);
}

/* Between the square's edges the integral removes the friction's error. */
void test_square_settles(void)
{
    sil_run_result_t r;
    cl_run(&rc, "square", &r);
    show("square, default ki", &r);
    TEST_ASSERT_TRUE(r.metrics.rms_err_m_per_s <= 0.002);
}

/* A 1 um encoder (the mean velocity over the period) with 1 mm/s noise:
 * the PI compares with the mid-period set-point (rob_vel_avg auto). */
void test_encoder_and_noise(void)
{
    sil_run_result_t r;
    rc.world.sensor.resolution_m = 1e-6;
    rc.world.sensor.noise_std_m_per_s = 1e-3;
    rc.fw.gains.ki_per_s2 = 8.0e4f;
    cl_run(&rc, "sine", &r);
    show("sine, encoder + noise", &r);
    TEST_ASSERT_TRUE(r.metrics.rms_err_m_per_s <= 0.004);
}

/* The square's edges at a 1500 N limit: each edge clips the force for
 * some 0.15 s (a 20 m/s step at about 135 m/s^2).  A wound-up integral would
 * hold |I| ~ 1.5 m after it, k_i I ~ 1.5e4 m/s^2, and overshoot by metres
 * per second; with the anti-windup the settled error (0.2 s after each
 * edge left out) is 0.0069 m/s RMS, 0.047 m/s at most, measured. */
void test_force_limit_does_not_wind_up(void)
{
    sil_run_result_t r;
    rc.fw.force_max_n = 1500.0f;
    rc.world.actuator.force_max_n = 1500.0;
    cl_run(&rc, "square", &r);
    show("square, 1500 N limit", &r);
    TEST_ASSERT_TRUE(r.metrics.max_abs_u_n <= 1500.0 + 1e-3);
    TEST_ASSERT_TRUE(r.drive.comp.saturations > 100u);
    TEST_ASSERT_TRUE(r.drive.adapt_frozen > 0u);   /* the integration was held */
    TEST_ASSERT_TRUE(r.metrics.rms_err_m_per_s <= 0.02);
    TEST_ASSERT_TRUE(r.metrics.max_abs_err_m_per_s <= 0.1);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_sine_default_ki);
    RUN_TEST(test_sine_high_ki);
    RUN_TEST(test_pi_beats_none_on_the_sine);
    RUN_TEST(test_square_settles);
    RUN_TEST(test_encoder_and_noise);
    RUN_TEST(test_force_limit_does_not_wind_up);
    return UNITY_END();
}
