/*
 * test_app.c - the application layer against a fake HAL: the tick reads the
 * encoder, steps the compensator and commands the force; disabled means 0 N;
 * sensor and actuator faults are counted and give 0 N; the force limit is
 * the tighter of config and port; set-points are validated.
 */
#include <math.h>
#include "unity.h"
#include "expect_assert.h"
#include "epac/epac_app.h"
#include "fake_hal.h"

#define TOL_FORCE_N 1.0e-3f
#define TOL_EXACT 0.0f   /* a value stored or copied, not computed */

void test_starts_disabled_and_commands_zero(void);
void test_enabled_tick_matches_a_bare_compensator(void);
void test_sensor_fault_gives_zero_and_counts(void);
void test_nan_velocity_is_a_sensor_fault(void);
void test_actuator_refusal_counted(void);
void test_force_limit_is_the_tighter_one(void);
void test_setpoint_validation(void);
void test_disable_commands_zero_at_once(void);
void test_exec_time_measured_with_hal_clock(void);
void test_bad_config_refused(void);
void test_setpoint_first_order_hold(void);
void test_programmer_bugs_assert(void);
void test_reinit_clears_a_used_app(void);
void test_force_limit_merge_edges(void);
void test_velocity_kind_auto_asks_the_port(void);
void test_enable_edge_resets_and_repeat_keeps(void);
void test_any_encoder_error_is_a_sensor_fault_and_loses_the_sample(void);
void test_sensor_fault_wins_over_actuator_refusal(void);
void test_overspeed_exactly_at_the_limit_and_only_enabled(void);
void test_good_ticks_are_no_comp_faults(void);
void test_setpoint_age_saturates(void);
void test_exec_time_keeps_the_maximum(void);
void test_force_set_point_refusals_and_clearing(void);
void test_force_set_point_ramps_at_its_rate(void);
void test_force_mode_speed_limit(void);

static epac_config_f32_t cfg;
static epac_app_t app;

void setUp(void)
{
    fake_hal_reset();
    epac_config_default_f32(&cfg);
    cfg.force_max_n = 0.0f;     /* the paper's idealised actuator ... */
    cfg.v_max_m_per_s = 0.0f;   /* ... and no velocity limit */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_init(&app, &cfg, NULL));
}

void tearDown(void)
{
}

void test_starts_disabled_and_commands_zero(void)
{
    fake_hal.velocity_m_per_s = 1.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_setpoint(&app, 2.0f, 0.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.force_calls);
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 0.0f, fake_hal.last_force_n);
    TEST_ASSERT_EQUAL_UINT32(0u, app.comp.counters.steps);
}

void test_enabled_tick_matches_a_bare_compensator(void)
{
    epac_compensator_f32_t ref;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_init_f32(&ref, &cfg, NULL));
    epac_app_enable(&app, true);
    for (int n = 0; n < 50; n++) {
        const float t = (float)n * cfg.dt_s;
        const float vd = sinf(10.0f * t);
        const float vd_dot = 10.0f * cosf(10.0f * t);
        fake_hal.velocity_m_per_s = 0.8f * vd;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_setpoint(&app, vd, vd_dot));
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
        const epac_comp_in_f32_t in = {0.8f * vd, vd, vd_dot, cfg.dt_s};
        epac_comp_out_f32_t out;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_compensator_step_f32(&ref, &in, &out));
        TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, out.u_n, fake_hal.last_force_n);
        /* the read-only view is the compensator the tick stepped */
        const epac_compensator_f32_t *c = epac_app_compensator(&app);
        TEST_ASSERT_TRUE(c == &app.comp);
        TEST_ASSERT_FLOAT_WITHIN(0.0f, out.alpha_hat, epac_compensator_output(c)->alpha_hat);
    }
    TEST_ASSERT_EQUAL_UINT32(50u, fake_hal.encoder_calls);
    TEST_ASSERT_EQUAL_UINT32(50u, app.counters.ticks);
}

void test_sensor_fault_gives_zero_and_counts(void)
{
    epac_app_enable(&app, true);
    fake_hal.velocity_m_per_s = 1.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_setpoint(&app, 2.0f, 0.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_TRUE(fabsf(fake_hal.last_force_n) > 1.0f);
    fake_hal.encoder_status = EPAC_ERR_SENSOR;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_SENSOR, epac_app_tick(&app));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 0.0f, fake_hal.last_force_n);
    TEST_ASSERT_EQUAL_UINT32(1u, app.counters.sensor_faults);
    fake_hal.encoder_status = EPAC_OK;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_TRUE(fabsf(fake_hal.last_force_n) > 1.0f);
}

void test_nan_velocity_is_a_sensor_fault(void)
{
    epac_app_enable(&app, true);
    fake_hal.velocity_m_per_s = NAN;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_SENSOR, epac_app_tick(&app));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 0.0f, fake_hal.last_force_n);
    fake_hal.velocity_m_per_s = INFINITY;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_SENSOR, epac_app_tick(&app));
    TEST_ASSERT_EQUAL_UINT32(2u, app.counters.sensor_faults);
    TEST_ASSERT_EQUAL_UINT32(0u, app.comp.counters.steps);
}

void test_actuator_refusal_counted(void)
{
    epac_app_enable(&app, true);
    fake_hal.motor_status = EPAC_ERR_ACTUATOR;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_ACTUATOR, epac_app_tick(&app));
    TEST_ASSERT_EQUAL_UINT32(1u, app.counters.actuator_faults);
}

void test_force_limit_is_the_tighter_one(void)
{
    /* port 80 N, config none -> 80 N */
    fake_hal.force_limit_n = 80.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_init(&app, &cfg, NULL));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 80.0f, app.comp.force_max_n);
    /* port 80 N, config 50 N -> 50 N */
    cfg.force_max_n = 50.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_init(&app, &cfg, NULL));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 50.0f, app.comp.force_max_n);
    /* port unlimited, config 50 N -> 50 N; and a tick is clipped to it */
    fake_hal.force_limit_n = INFINITY;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_init(&app, &cfg, NULL));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 50.0f, app.comp.force_max_n);
    epac_app_enable(&app, true);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_setpoint(&app, 5.0f, 0.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 50.0f, fake_hal.last_force_n);
}

void test_setpoint_validation(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_setpoint(&app, 1.5f, -2.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_FINITE, epac_app_set_setpoint(&app, NAN, 0.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_FINITE, epac_app_set_setpoint(&app, 0.0f, INFINITY));
    /* beyond the velocity limit: refused, the old set-point kept */
    cfg.v_max_m_per_s = 2.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_init(&app, &cfg, NULL));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_setpoint(&app, 1.5f, -2.0f));
    const float vmax = app.cfg.v_max_m_per_s;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_app_set_setpoint(&app, 1.001f * vmax, 0.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_app_set_setpoint(&app, -1.001f * vmax, 0.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 1.5f, app.sp.cmd_vd_m_per_s);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_setpoint(&app, vmax, 0.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_setpoint(&app, 1.5f, -2.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 1.5f, app.sp.cmd_vd_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, -2.0f, app.sp.cmd_ad_m_per_s2);
}

void test_disable_commands_zero_at_once(void)
{
    epac_app_enable(&app, true);
    fake_hal.velocity_m_per_s = 1.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_setpoint(&app, 2.0f, 0.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_TRUE(fabsf(fake_hal.last_force_n) > 1.0f);
    epac_app_enable(&app, false);
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 0.0f, fake_hal.last_force_n);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 0.0f, fake_hal.last_force_n);
}

void test_exec_time_measured_with_hal_clock(void)
{
    fake_hal.clock_step_us = 7u;   /* each clock read advances 7 us */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_EQUAL_UINT32(7u, app.counters.exec_us_max);
    /* wrap-around of the 32-bit clock still gives the right difference */
    fake_hal.clock_us = 0xFFFFFFFCu;
    fake_hal.clock_step_us = 9u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_EQUAL_UINT32(9u, app.counters.exec_us_max);
}

/* A refused config changes nothing: the application keeps the config and
 * compensator it had (here the setUp's) and drives with them; storage that
 * was never built commands 0 N and counts the failed steps. */
void test_bad_config_refused(void)
{
    epac_param_id_t bad = EPAC_PARAM_NONE;
    epac_config_f32_t bad_cfg = cfg;
    bad_cfg.model.fs_n = 10.0f;   /* below f_m = 50 */
    bad_cfg.gains.k_per_s = 50.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_ORDER, epac_app_init(&app, &bad_cfg, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_FS, bad);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 200.0f, app.cfg.model.fs_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 100.0f, app.cfg.gains.k_per_s);
    epac_app_enable(&app, true);
    fake_hal.velocity_m_per_s = 1.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_TRUE(fabsf(fake_hal.last_force_n) > 1.0f);
    TEST_ASSERT_EQUAL_UINT32(0u, app.counters.comp_faults);

    static epac_app_t never_built;   /* zeroed storage */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_ORDER, epac_app_init(&never_built, &bad_cfg, NULL));
    epac_app_enable(&never_built, true);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE, epac_app_tick(&never_built));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 0.0f, fake_hal.last_force_n);
    TEST_ASSERT_EQUAL_UINT32(1u, never_built.counters.comp_faults);
}

/* Between set-points v_d moves along v̇_d (first-order hold) for at most
 * 0.1 s: set 1 m/s with 10 m/s^2, then 5 ticks of 1 ms give 1.04 m/s at the
 * fifth (ages 0..4 ms); after 0.1 s it holds at 2 m/s. */
void test_setpoint_first_order_hold(void)
{
    epac_app_enable(&app, true);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_setpoint(&app, 1.0f, 10.0f));
    for (int n = 0; n < 5; n++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
        TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 1.0f + 10.0f * 1e-3f * (float)n, app.vd_used_m_per_s);
    }
    for (int n = 0; n < 300; n++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    }
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 2.0f, app.vd_used_m_per_s);
    /* a new set-point is used as it is */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_setpoint(&app, -3.0f, 0.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, -3.0f, app.vd_used_m_per_s);
}

/* Run the app enabled for a few ticks with v != v_d, so that the set-point,
 * the hold, the compensator and the counters all move. */
static void run_a_little(void)
{
    epac_app_enable(&app, true);
    fake_hal.velocity_m_per_s = 1.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_setpoint(&app, 2.0f, 5.0f));
    for (int n = 0; n < 20; n++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    }
}

/* The drive re-initialises the app on every parameter write: a used app is
 * then exactly as a first init leaves it (no old set-point, speed or force). */
void test_reinit_clears_a_used_app(void)
{
    run_a_little();
    TEST_ASSERT_TRUE(fabsf(app.u_n) > 1.0f);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_init(&app, &cfg, NULL));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, app.sp.cmd_vd_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, app.sp.cmd_ad_m_per_s2);
    TEST_ASSERT_EQUAL_UINT32(0u, app.sp.age);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, app.vd_used_m_per_s);
    TEST_ASSERT_FALSE(app.enabled);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, app.v_meas_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, app.u_n);
    TEST_ASSERT_EQUAL_UINT32(0u, app.counters.ticks);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, app.last_status);
}

/* The port's limit is INFINITY (none) or a value inside force_max's range,
 * and applies when it is tighter than the config's; any other value (0, a
 * negative one, NaN, outside 1e-3..1e7 N) is one the drive cannot use: init
 * refuses it as the port's error and leaves the application as it was.  A
 * config limit that is not 0 ("none") or in range is refused, whatever the
 * port says. */
void test_force_limit_merge_edges(void)
{
    static const struct {
        float port_n, cfg_n, want_n;
    } cases[] = {
        {INFINITY, 50.0f, 50.0f}, /* a port without a limit of its own */
        {INFINITY, 0.0f, 0.0f},
        {0.5f, 0.0f, 0.5f},       /* a small actuator */
        {100.0f, 200.0f, 100.0f}, /* the port is tighter */
        {100.0f, 0.5f, 0.5f},     /* the config is tighter */
        {100.0f, 100.0f, 100.0f},
        {1.0e-3f, 0.0f, 1.0e-3f}, /* the ends of the range */
        {1.0e7f, 0.0f, 1.0e7f},
    };
    for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        fake_hal.force_limit_n = cases[i].port_n;
        cfg.force_max_n = cases[i].cfg_n;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_init(&app, &cfg, NULL));
        TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, cases[i].want_n, app.comp.force_max_n);
    }
    static const float unusable[] = {0.0f, -5.0f, 9.99e-4f, 1.0e-4f, 1.01e7f, 1.0e8f,
                                     -INFINITY, NAN};
    cfg.force_max_n = 50.0f;
    cfg.gains.k_per_s = 60.0f;
    for (size_t i = 0; i < sizeof(unusable) / sizeof(unusable[0]); i++) {
        epac_param_id_t bad = EPAC_PARAM_NONE;
        fake_hal.force_limit_n = unusable[i];
        TEST_ASSERT_FALSE(epac_app_port_limit_usable(unusable[i]));
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_PORT, epac_app_init(&app, &cfg, &bad));
        TEST_ASSERT_EQUAL_INT(EPAC_PARAM_FORCE_MAX, bad);
        /* the application of the last good init, unchanged */
        TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 1.0e7f, app.comp.force_max_n);
        TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 100.0f, app.cfg.gains.k_per_s);
    }
    TEST_ASSERT_EQUAL_STRING("port", epac_status_str(EPAC_ERR_PORT));
    epac_param_id_t bad = EPAC_PARAM_NONE;
    fake_hal.force_limit_n = 100.0f;
    cfg.force_max_n = -1.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_app_init(&app, &cfg, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_FORCE_MAX, bad);
}

/* rob_vel_avg 2 (auto, the default) takes the kind of velocity the port's
 * encoder gives; 0 and 1 are the user's and stay, whatever the port says. */
void test_velocity_kind_auto_asks_the_port(void)
{
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, EPAC_ROB_VEL_AVG_AUTO, cfg.robust.vel_avg);   /* the default */
    static const struct {
        float setting;
        bool port_mean;
        bool want_mean;
    } cases[] = {
        {EPAC_ROB_VEL_AVG_AUTO, false, false},
        {EPAC_ROB_VEL_AVG_AUTO, true, true},
        {0.0f, true, false},
        {1.0f, false, true},
    };
    for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        fake_hal.velocity_is_mean = cases[i].port_mean;
        cfg.robust.vel_avg = cases[i].setting;
        cfg.mode = EPAC_MODE_ROBUST;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_init(&app, &cfg, NULL));
        TEST_ASSERT_EQUAL_INT(cases[i].want_mean, app.comp.robust.vel_avg);
        TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, cases[i].want_mean ? 1.0f : 0.0f, app.cfg.robust.vel_avg);
    }
}

/* Enable from disabled starts the compensator afresh (α̂ = α̂0, unprimed);
 * a repeated Enable changes nothing: no reset, no 0 N glitch; a repeated
 * Disable keeps the last estimates (status, telemetry) until the next Enable. */
void test_enable_edge_resets_and_repeat_keeps(void)
{
    run_a_little();
    const float ahat = app.comp.adapt.alpha_hat;
    const float vhat = app.comp.observer.vhat_m_per_s;
    TEST_ASSERT_TRUE(ahat != cfg.gains.alpha_hat0);
    const uint32_t calls = fake_hal.force_calls;
    const float force = fake_hal.last_force_n;
    epac_app_enable(&app, true);   /* again */
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, ahat, app.comp.adapt.alpha_hat);
    TEST_ASSERT_TRUE(app.comp.primed);
    TEST_ASSERT_EQUAL_UINT32(calls, fake_hal.force_calls);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, force, fake_hal.last_force_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, force, app.u_n);
    epac_app_enable(&app, false);
    epac_app_enable(&app, false);   /* again */
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, ahat, app.comp.adapt.alpha_hat);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, ahat, app.comp.out.alpha_hat);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, vhat, app.comp.observer.vhat_m_per_s);
    epac_app_enable(&app, true);   /* the rising edge */
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, cfg.gains.alpha_hat0, app.comp.adapt.alpha_hat);
    TEST_ASSERT_FALSE(app.comp.primed);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, app.comp.observer.vhat_m_per_s);
}

/* Whatever error the port's encoder read returns, the tick reports
 * EPAC_ERR_SENSOR (the status the drive counts), commands 0 N, and tells the
 * compensator the sample is lost: the next good sample starts afresh. */
void test_any_encoder_error_is_a_sensor_fault_and_loses_the_sample(void)
{
    static const epac_status_t errs[] = {EPAC_ERR_BUSY, EPAC_ERR_INPUT, EPAC_ERR_SENSOR};
    for (size_t i = 0; i < sizeof(errs) / sizeof(errs[0]); i++) {
        fake_hal_reset();
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_init(&app, &cfg, NULL));
        run_a_little();
        TEST_ASSERT_TRUE(app.comp.primed);
        fake_hal.encoder_status = errs[i];
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_SENSOR, epac_app_tick(&app));
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_SENSOR, app.last_status);
        TEST_ASSERT_EQUAL_UINT32(1u, app.counters.sensor_faults);
        TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, fake_hal.last_force_n);
        TEST_ASSERT_FALSE(app.comp.primed);
        TEST_ASSERT_FALSE(app.comp.observer.primed);
        TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, app.comp.u_prev_n);
    }
}

/* A failed encoder read and a refused force in the same tick: the sensor
 * fault is what the tick reports (it came first), both are counted. */
void test_sensor_fault_wins_over_actuator_refusal(void)
{
    epac_app_enable(&app, true);
    fake_hal.encoder_status = EPAC_ERR_SENSOR;
    fake_hal.motor_status = EPAC_ERR_ACTUATOR;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_SENSOR, epac_app_tick(&app));
    TEST_ASSERT_EQUAL_UINT32(1u, app.counters.sensor_faults);
    TEST_ASSERT_EQUAL_UINT32(1u, app.counters.actuator_faults);
}

/* Overspeed is |v| > 1.25 v_max, 100 m/s for v_max = 80 m/s: exactly
 * 100 m/s is not, and a disabled drive pushed by hand is never in overspeed. */
void test_overspeed_exactly_at_the_limit_and_only_enabled(void)
{
    cfg.v_max_m_per_s = 80.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_init(&app, &cfg, NULL));
    const float limit = EPAC_OVERSPEED_FACTOR * cfg.v_max_m_per_s;
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 100.0f, limit);
    fake_hal.velocity_m_per_s = 2.0f * limit;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_EQUAL_UINT32(0u, app.counters.overspeed);
    epac_app_enable(&app, true);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_setpoint(&app, cfg.v_max_m_per_s, 0.0f));
    fake_hal.velocity_m_per_s = limit;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    fake_hal.velocity_m_per_s = -limit;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_EQUAL_UINT32(0u, app.counters.overspeed);
    fake_hal.velocity_m_per_s = -1.001f * limit;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_OVERSPEED, epac_app_tick(&app));
    TEST_ASSERT_EQUAL_UINT32(1u, app.counters.overspeed);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.0f, fake_hal.last_force_n);
}

void test_good_ticks_are_no_comp_faults(void)
{
    run_a_little();
    TEST_ASSERT_EQUAL_UINT32(0u, app.counters.comp_faults);
    TEST_ASSERT_EQUAL_UINT32(20u, app.comp.counters.steps);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, app.last_status);
}

/* A set-point left alone for 2^32 ticks (49.7 days at 1 kHz) keeps its age
 * at the maximum instead of wrapping to 0, so the hold does not restart. */
void test_setpoint_age_saturates(void)
{
    epac_app_enable(&app, true);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_setpoint(&app, 1.0f, 10.0f));
    app.sp.age = UINT32_MAX - 1u;
    for (int n = 0; n < 3; n++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
        TEST_ASSERT_EQUAL_UINT32(UINT32_MAX, app.sp.age);
        TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 2.0f, app.vd_used_m_per_s);
    }
}

/* exec_us_max is the longest tick so far: a shorter one does not lower it. */
void test_exec_time_keeps_the_maximum(void)
{
    fake_hal.clock_step_us = 9u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    fake_hal.clock_step_us = 3u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_EQUAL_UINT32(9u, app.counters.exec_us_max);
}

#define APP_C "firmware/src/epac_app.c"

/* Programmer bugs trip EPAC_ASSERT: a NULL application or config. */
void test_programmer_bugs_assert(void)
{
    EXPECT_EPAC_ASSERT(APP_C, (void)epac_app_init(NULL, &cfg, NULL));
    EXPECT_EPAC_ASSERT(APP_C, (void)epac_app_init(&app, NULL, NULL));
    EXPECT_EPAC_ASSERT(APP_C, (void)epac_app_set_setpoint(NULL, 0.0f, 0.0f));
    EXPECT_EPAC_ASSERT(APP_C, epac_app_enable(NULL, true));
    EXPECT_EPAC_ASSERT(APP_C, (void)epac_app_tick(NULL));
}

/* The force mode's set-point: refused outside the mode (state) and when
 * not finite; the force within the limit from the next tick on, the
 * set-point in use 0; cleared by an enable, a disable and a stop ramp,
 * which the PI law then tracks. */
void test_force_set_point_refusals_and_clearing(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE, epac_app_set_force(&app, 1.0f, 0.0f));   /* adaptive */
    cfg.mode = EPAC_MODE_FORCE;
    cfg.force_max_n = 200.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_init(&app, &cfg, NULL));
    fake_hal.velocity_m_per_s = 0.25f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_force(&app, 5.0f, 0.0f));
    epac_app_enable(&app, true);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, app.fd_n);   /* never an old set-point */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_FINITE, epac_app_set_force(&app, NAN, 0.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_FINITE, epac_app_set_force(&app, -INFINITY, 0.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_FINITE, epac_app_set_force(&app, 1.0f, NAN));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_FINITE, epac_app_set_force(&app, 1.0f, INFINITY));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_force(&app, 350.0f, 0.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 200.0f, fake_hal.last_force_n);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 200.0f, app.u_n);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, app.vd_used_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, app.vd_dot_used_m_per_s2);
    TEST_ASSERT_TRUE(app.comp.out.saturated);
    /* a stop ramp: f_d 0, the PI law brakes from the measured velocity */
    epac_app_stop(&app, 10.0f);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, app.fd_n);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_TRUE(app.vd_used_m_per_s > 0.2f && app.vd_used_m_per_s < 0.25f);
    TEST_ASSERT_TRUE(fake_hal.last_force_n < 0.0f);
    epac_app_enable(&app, false);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_force_n);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, app.fd_n);
}

/* The force set-point's ramp: the set-point in use moves toward f_d by the
 * rate that came with it a tick, lands on f_d and stays; the force
 * applied is the ramp's (within the limit); a new set-point ramps from
 * where the last one's ramp stands, a rate of 0 takes f_d at once, a
 * negative rate is refused; an enable starts again from 0 N. */
void test_force_set_point_ramps_at_its_rate(void)
{
    cfg.mode = EPAC_MODE_FORCE;
    cfg.force_max_n = 1000.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_init(&app, &cfg, NULL));
    epac_app_enable(&app, true);
    const float dt = cfg.dt_s;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_force(&app, 30.0f, 200.0f));
    const int n_ramp = (int)lroundf(30.0f / (200.0f * dt));   /* 150 ticks */
    for (int k = 1; k <= n_ramp + 20; k++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
        const float want = (k <= n_ramp) ? 200.0f * (float)k * dt : 30.0f;
        TEST_ASSERT_FLOAT_WITHIN(1e-3f, want, app.fd_used_n);
        TEST_ASSERT_FLOAT_WITHIN(1e-3f, want, fake_hal.last_force_n);
        TEST_ASSERT_FLOAT_WITHIN(0.0f, app.u_n, fake_hal.last_force_n);
    }
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 30.0f, fake_hal.last_force_n);   /* on f_d, not past it */
    /* down from where it stands, at the new rate */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_force(&app, -5.0f, 100.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 30.0f - 100.0f * dt, fake_hal.last_force_n);
    /* a rate of 0: at once */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_force(&app, 0.0f, 0.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_force_n);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_app_set_force(&app, 10.0f, -1.0f));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, app.fd_rate_n_per_s);   /* the old one kept */
    /* the limit applies to the ramp's force */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_force(&app, 2000.0f, 1.0e6f));
    for (int k = 0; k < 3; k++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    }
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 2000.0f, app.fd_used_n);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 1000.0f, fake_hal.last_force_n);
    /* an enable starts the ramp again from 0 N */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_force(&app, 10.0f, 200.0f));
    epac_app_enable(&app, false);
    epac_app_enable(&app, true);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, app.fd_rate_n_per_s);
    for (int k = 0; k < 5; k++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
        TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_force_n);
    }
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_force(&app, 10.0f, 200.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 200.0f * dt, fake_hal.last_force_n);
}

/* The force mode's speed limit: at |v| >= v_max no force that pushes the
 * axis further out (0 N, flagged as the velocity limit), a force against
 * the motion taken, below v_max the set-point's ramp again from 0 N. */
void test_force_mode_speed_limit(void)
{
    cfg.mode = EPAC_MODE_FORCE;
    cfg.force_max_n = 1000.0f;
    cfg.v_max_m_per_s = 1.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_init(&app, &cfg, NULL));
    epac_app_enable(&app, true);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_force(&app, 50.0f, 0.0f));
    fake_hal.velocity_m_per_s = 1.05f;          /* over v_max, under the overspeed */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_force_n);
    TEST_ASSERT_EQUAL_UINT8(EPAC_SP_LIMITED_V, app.sp.limited);
    fake_hal.velocity_m_per_s = -1.05f;         /* the force brakes it: taken */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 50.0f, fake_hal.last_force_n);
    TEST_ASSERT_EQUAL_UINT8(0u, app.sp.limited);
    fake_hal.velocity_m_per_s = 0.5f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 50.0f, fake_hal.last_force_n);
    /* a ramp clamped at the limit starts again from 0 N below it */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_set_force(&app, 50.0f, 1000.0f));
    fake_hal.velocity_m_per_s = 1.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_force_n);
    fake_hal.velocity_m_per_s = 0.9f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_app_tick(&app));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 1000.0f * cfg.dt_s, fake_hal.last_force_n);
    TEST_ASSERT_EQUAL_UINT8(0u, app.sp.limited);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_starts_disabled_and_commands_zero);
    RUN_TEST(test_enabled_tick_matches_a_bare_compensator);
    RUN_TEST(test_sensor_fault_gives_zero_and_counts);
    RUN_TEST(test_nan_velocity_is_a_sensor_fault);
    RUN_TEST(test_actuator_refusal_counted);
    RUN_TEST(test_force_limit_is_the_tighter_one);
    RUN_TEST(test_setpoint_validation);
    RUN_TEST(test_disable_commands_zero_at_once);
    RUN_TEST(test_exec_time_measured_with_hal_clock);
    RUN_TEST(test_bad_config_refused);
    RUN_TEST(test_setpoint_first_order_hold);
    RUN_TEST(test_programmer_bugs_assert);
    RUN_TEST(test_reinit_clears_a_used_app);
    RUN_TEST(test_force_limit_merge_edges);
    RUN_TEST(test_velocity_kind_auto_asks_the_port);
    RUN_TEST(test_enable_edge_resets_and_repeat_keeps);
    RUN_TEST(test_any_encoder_error_is_a_sensor_fault_and_loses_the_sample);
    RUN_TEST(test_sensor_fault_wins_over_actuator_refusal);
    RUN_TEST(test_overspeed_exactly_at_the_limit_and_only_enabled);
    RUN_TEST(test_good_ticks_are_no_comp_faults);
    RUN_TEST(test_setpoint_age_saturates);
    RUN_TEST(test_exec_time_keeps_the_maximum);
    RUN_TEST(test_force_set_point_refusals_and_clearing);
    RUN_TEST(test_force_set_point_ramps_at_its_rate);
    RUN_TEST(test_force_mode_speed_limit);
    return UNITY_END();
}
