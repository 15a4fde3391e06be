/*
 * test_drive.c - the CAN drive's states in simulated time against the fake
 * HAL: the state machine (Enable, Disable, EmergencyStop, ClearFault, the
 * QuickStop latch, the direct API's commands and what each returns in each
 * state), the watchdog, the heartbeat's timing (every 100 ms, at once on a
 * state change, with uneven ticks and a clock that runs during the tick),
 * the sensor and actuator faults, the power stage (epac_hal_motor_enable)
 * following the state, the events the drive's tick reports by itself, the
 * programmer bugs that trip EPAC_ASSERT and the state and fault names.
 *
 * The fixture (setUp's node dut, inject/tick and the frame helpers, NODE) is
 * tests/support/drive_fixture.h; the drive's invariants
 * (tests/support/drive_check.h) are checked after every tick.  Frames are
 * built with the generated codec (epac_can.h), the same one the firmware
 * uses; test_codec_conformance.py holds that codec against cantools in
 * Python.  tests/test_drive_robust.c runs this file
 * unchanged in the robust mode.
 */
#include <math.h>
#include <string.h>
#include "unity.h"
#include "expect_assert.h"
#include "epac/epac_drive.h"
#include "epac_can.h"
#include "drive_fixture.h"

void test_starts_disabled_and_sends_heartbeat(void);
void test_tick_alone_reports_events_and_sends_nothing(void);
void test_tick_reports_saturation_only_while_enabled(void);
void test_estimates_read_only_in_the_robust_mode(void);
void test_enable_disable_cycle(void);
void test_emergency_stop_latches_until_cleared(void);
void test_broadcast_emergency_stop(void);
void test_watchdog_trips_and_force_is_zero_in_the_same_tick(void);
void test_watchdog_fed_only_by_set_velocity(void);
void test_watchdog_off(void);
void test_heartbeat_every_100_ms_with_counter(void);
void test_sensor_faults_fault_the_drive_after_5_periods(void);
void test_actuator_refusal_faults_the_drive(void);
void test_enable_restarts_the_watchdog(void);
void test_good_read_resets_the_sensor_fault_run(void);
void test_enable_resets_the_sensor_fault_run(void);
void test_direct_api_without_frames(void);
void test_heartbeat_at_once_on_every_state_change(void);
void test_power_stage_follows_the_state(void);
void test_power_stage_refusing_to_switch_on_faults_the_drive(void);
void test_programmer_bugs_assert(void);
void test_state_and_fault_names(void);
void test_command_results_in_every_state(void);
void test_enable_restarts_the_sensor_fault_count(void);
void test_actuator_refusal_after_sensor_errors_is_an_actuator_fault(void);
void test_uneven_ticks_watchdog_and_heartbeat(void);
void test_watchdog_of_1_ms_and_only_while_enabled(void);
void test_watchdog_and_heartbeat_with_a_clock_that_runs_during_the_tick(void);

void setUp(void)
{
    drive_fixture_set_up(EPAC_DRIVE_TEST_MODE);
}

void tearDown(void)
{
}

void test_starts_disabled_and_sends_heartbeat(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_DRIVE_TEST_MODE, dut.drive.app.comp.mode);
    fake_hal.velocity_m_per_s = 0.5f;
    send_setvel(2.0f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, dut.drive.state);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_force_n);
    const struct epac_can_heartbeat_t hb = last_heartbeat();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STATE_SWITCH_ON_DISABLED, hb.state);
    TEST_ASSERT_EQUAL_UINT8(1u, hb.flag_watchdog_on);
}

void test_enable_disable_cycle(void)
{
    fake_hal.velocity_m_per_s = 0.5f;
    enable_and_run();
    TEST_ASSERT_TRUE(fabsf(fake_hal.last_force_n) > 1.0f);   /* it drives */
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_DISABLE_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, dut.drive.state);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_force_n);
    enable_and_run();   /* and again */
}

void test_emergency_stop_latches_until_cleared(void)
{
    fake_hal.velocity_m_per_s = 0.5f;
    enable_and_run();
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_EMERGENCY_STOP_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_QUICK_STOP_ACTIVE, dut.drive.state);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_force_n);
    /* Enable and Disable do not leave the latch */
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_DISABLE_CHOICE);
    send_setvel(1.0f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_QUICK_STOP_ACTIVE, dut.drive.state);
    TEST_ASSERT_EQUAL_UINT32(2u, dut.proto.counters.rej_state);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_force_n);
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, dut.drive.state);
    enable_and_run();
}

void test_broadcast_emergency_stop(void)
{
    enable_and_run();
    send_command(EPAC_NODE_BROADCAST, EPAC_CAN_COMMAND_COMMAND_EMERGENCY_STOP_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_QUICK_STOP_ACTIVE, dut.drive.state);
}

/* Enabled with SetVelocity every tick for 300 ms, then silence: the fault
 * comes at the first tick >= 100 ms after the last SetVelocity, and that
 * tick already commands 0 N. */
void test_watchdog_trips_and_force_is_zero_in_the_same_tick(void)
{
    fake_hal.velocity_m_per_s = 0.5f;
    enable_and_run();
    for (int n = 0; n < 300; n++) {
        send_setvel(1.0f, 0.0f);
        tick();
        TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    }
    const uint32_t last_feed_us = dut.drive.last_setvel_us;
    int n = 0;
    while (dut.drive.state == EPAC_STATE_OPERATION_ENABLED && n < 1000) {
        TEST_ASSERT_TRUE(fabsf(fake_hal.last_force_n) > 0.0f);
        tick();
        n++;
    }
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_WATCHDOG, dut.drive.fault);
    /* the 100th tick after the last feed: 100 ms, give or take what the
     * running clock adds within the ticks (under half a period) */
    TEST_ASSERT_EQUAL_INT(100, n);
    const uint32_t quiet_us = dut.drive.now_us - last_feed_us;
    TEST_ASSERT_TRUE(quiet_us >= 100000u && quiet_us < 100000u + TICK_US / 2u);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_force_n);
    TEST_ASSERT_EQUAL_UINT32(1u, dut.drive.counters.watchdog_trips);
    ticks(100);   /* the heartbeat reports it */
    const struct epac_can_heartbeat_t hb = last_heartbeat();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STATE_FAULT, hb.state);
    TEST_ASSERT_EQUAL_UINT8(EPAC_FAULT_WATCHDOG, hb.fault_code);
    /* a fault needs ClearFault; Enable alone is refused */
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
}

/* Commands, parameter reads and version queries do not feed it. */
void test_watchdog_fed_only_by_set_velocity(void)
{
    enable_and_run();
    for (int n = 0; n < 150; n++) {
        send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
        epac_can_frame_t q = mk(NODE, EPAC_CMD_VERSION_QUERY, 0u);
        inject(&q);
        tick();
    }
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_WATCHDOG, dut.drive.fault);
}

void test_watchdog_off(void)
{
    dcfg.watchdog_ms = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&dut, &cfg, &dcfg, NULL));
    enable_and_run();
    ticks(2000);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    TEST_ASSERT_EQUAL_UINT8(0u, last_heartbeat().flag_watchdog_on);
}

void test_heartbeat_every_100_ms_with_counter(void)
{
    ticks(1000);   /* t = 0 ... 0.999 s */
    TEST_ASSERT_EQUAL_UINT32(10u, count_tx(EPAC_CMD_HEARTBEAT));
    TEST_ASSERT_EQUAL_UINT8(9u, last_heartbeat().counter);
}

/* One or four failed encoder reads give 0 N for those periods and no fault;
 * the fifth in a row faults the drive (EPAC_SENSOR_FAULT_TICKS). */
void test_sensor_faults_fault_the_drive_after_5_periods(void)
{
    fake_hal.velocity_m_per_s = 0.5f;
    enable_and_run();
    for (int n = 0; n < 4; n++) {
        fake_hal.encoder_status = EPAC_ERR_SENSOR;
        send_setvel(1.0f, 0.0f);
        tick();
        TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
        TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_force_n);
    }
    fake_hal.encoder_status = EPAC_OK;      /* a good read resets the count */
    send_setvel(1.0f, 0.0f);
    tick();
    TEST_ASSERT_TRUE(fabsf(fake_hal.last_force_n) > 0.0f);
    fake_hal.encoder_status = EPAC_ERR_SENSOR;
    for (unsigned n = 0; n < EPAC_SENSOR_FAULT_TICKS; n++) {
        send_setvel(1.0f, 0.0f);
        tick();
    }
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_SENSOR, dut.drive.fault);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_force_n);
}

void test_actuator_refusal_faults_the_drive(void)
{
    enable_and_run();
    fake_hal.motor_status = EPAC_ERR_ACTUATOR;
    send_setvel(1.0f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_ACTUATOR, dut.drive.fault);
    /* ClearFault brings it back to SwitchOnDisabled */
    fake_hal.motor_status = EPAC_OK;
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_NONE, dut.drive.fault);
}

/* Enable alone (no SetVelocity in that tick) after a long idle: the
 * watchdog counts from the Enable, not from some older SetVelocity. */
void test_enable_restarts_the_watchdog(void)
{
    fake_hal.velocity_m_per_s = 0.2f;
    send_setvel(0.5f, 0.0f);
    ticks(500);   /* disabled, so the old SetVelocity does not matter */
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    ticks(99);    /* the last of these ticks is 99 ms after the Enable's */
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    tick();       /* 100 ms */
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_WATCHDOG, dut.drive.fault);
}

/* 4 failed reads, a good one, 4 more: the good read restarts the count, so
 * there is no fault (5 in a row are needed). */
void test_good_read_resets_the_sensor_fault_run(void)
{
    fake_hal.velocity_m_per_s = 0.5f;
    enable_and_run();
    for (int round = 0; round < 3; round++) {
        fake_hal.encoder_status = EPAC_ERR_SENSOR;
        for (unsigned n = 0; n + 1u < EPAC_SENSOR_FAULT_TICKS; n++) {
            send_setvel(1.0f, 0.0f);
            tick();
        }
        fake_hal.encoder_status = EPAC_OK;
        send_setvel(1.0f, 0.0f);
        tick();
        TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    }
}

/* 4 failed reads, Disable, Enable, 1 failed read: no fault; the run of
 * failures restarts at Enable. */
void test_enable_resets_the_sensor_fault_run(void)
{
    fake_hal.velocity_m_per_s = 0.5f;
    enable_and_run();
    fake_hal.encoder_status = EPAC_ERR_SENSOR;
    for (unsigned n = 0; n + 1u < EPAC_SENSOR_FAULT_TICKS; n++) {
        send_setvel(1.0f, 0.0f);
        tick();
    }
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_DISABLE_CHOICE);
    tick();
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    send_setvel(1.0f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    fake_hal.encoder_status = EPAC_OK;
    send_setvel(1.0f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
}

/* A port without CAN drives through the API; the watchdog still holds. */
void test_direct_api_without_frames(void)
{
    fake_hal.velocity_m_per_s = 0.3f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_ENABLE));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_set_velocity(&dut.drive, 1.0f, 0.0f));
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    TEST_ASSERT_TRUE(fabsf(fake_hal.last_cmd_n) > 1.0f);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_FINITE, epac_drive_set_velocity(&dut.drive, NAN, 0.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_drive_command(&dut.drive, (epac_drive_cmd_t)9));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE,
                          epac_drive_param_write(&dut.drive, EPAC_PARAM_K, 50.0f, NULL));
    epac_param_id_t bad = EPAC_PARAM_NONE;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_READ_ONLY,
                          epac_drive_param_write(&dut.drive, EPAC_PARAM_DT, 0.002f, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_DISABLE));
    tick();
    /* the sampled PI loop's bound holds in every mode: k_i dt^2 = 10 */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_UNSTABLE,
                          epac_drive_param_write(&dut.drive, EPAC_PARAM_KI, 1.0e7f, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_KI, bad);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE,
                          epac_drive_param_write(&dut.drive, EPAC_PARAM_TELEMETRY_HZ, 1.0e-40f, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_TELEMETRY_HZ, bad);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_write(&dut.drive, EPAC_PARAM_K, 50.0f, &bad));
    float v = 0.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_read(&dut.drive, EPAC_PARAM_K, &v));
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 50.0f, v);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_UNKNOWN_PARAM, epac_drive_param_read(&dut.drive, (epac_param_id_t)99, &v));
}

/* A state change is reported in the tick that made it, so that a log shows
 * each state's stretch to the tick (epac-log relies on it). */
void test_heartbeat_at_once_on_every_state_change(void)
{
    ticks(10);
    const uint32_t hb0 = count_tx(EPAC_CMD_HEARTBEAT);
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    send_setvel(0.5f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT32(hb0 + 1u, count_tx(EPAC_CMD_HEARTBEAT));
    TEST_ASSERT_EQUAL_UINT8(EPAC_STATE_OPERATION_ENABLED, last_heartbeat().state);
    for (int n = 0; n < 20; n++) {   /* no change: no extra heartbeat */
        send_setvel(0.5f, 0.0f);
        tick();
    }
    TEST_ASSERT_EQUAL_UINT32(hb0 + 1u, count_tx(EPAC_CMD_HEARTBEAT));
    ticks(150);   /* the watchdog trips: that tick reports Fault */
    const struct epac_can_heartbeat_t hb = last_heartbeat();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STATE_FAULT, hb.state);
    TEST_ASSERT_EQUAL_UINT8(EPAC_FAULT_WATCHDOG, hb.fault_code);
    const uint32_t hb1 = count_tx(EPAC_CMD_HEARTBEAT);
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_UINT32(hb1 + 1u, count_tx(EPAC_CMD_HEARTBEAT));
    TEST_ASSERT_EQUAL_UINT8(EPAC_STATE_SWITCH_ON_DISABLED, last_heartbeat().state);
}

/* ---- the power stage ------------------------------------------------------------ */

void test_power_stage_follows_the_state(void)
{
    /* init switched it off once, explicitly */
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.motor_enable_calls);
    TEST_ASSERT_FALSE(fake_hal.motor_enabled);
    enable_and_run();
    TEST_ASSERT_TRUE(fake_hal.motor_enabled);
    TEST_ASSERT_EQUAL_UINT32(2u, fake_hal.motor_enable_calls);
    send_setvel(1.0f, 0.0f);
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);   /* already: no call */
    tick();
    TEST_ASSERT_EQUAL_UINT32(2u, fake_hal.motor_enable_calls);
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_DISABLE_CHOICE);
    tick();
    TEST_ASSERT_FALSE(fake_hal.motor_enabled);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_cmd_n);
    TEST_ASSERT_EQUAL_UINT32(3u, fake_hal.motor_enable_calls);
    enable_and_run();
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_EMERGENCY_STOP_CHOICE);
    tick();
    TEST_ASSERT_FALSE(fake_hal.motor_enabled);
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);   /* QS -> off: no call */
    tick();
    TEST_ASSERT_EQUAL_UINT32(5u, fake_hal.motor_enable_calls);
    enable_and_run();
    ticks(150);   /* no SetVelocity: the watchdog switches it off */
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_FALSE(fake_hal.motor_enabled);
    TEST_ASSERT_EQUAL_UINT32(7u, fake_hal.motor_enable_calls);
}

void test_power_stage_refusing_to_switch_on_faults_the_drive(void)
{
    fake_hal.motor_enable_status = EPAC_ERR_ACTUATOR;
    fake_hal.velocity_m_per_s = 0.5f;
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    send_setvel(1.0f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_ACTUATOR, dut.drive.fault);
    TEST_ASSERT_FALSE(fake_hal.motor_enabled);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_cmd_n);
    /* the Enable frame was carried out, not refused */
    TEST_ASSERT_EQUAL_UINT32(0u, dut.proto.counters.rx_rejected);
    TEST_ASSERT_EQUAL_UINT8(EPAC_FAULT_ACTUATOR, last_heartbeat().fault_code);
    /* the direct API says so */
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_ACTUATOR, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_ENABLE));
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_FALSE(fake_hal.motor_enabled);
    tick();
    fake_hal.motor_enable_status = EPAC_OK;
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    tick();
    enable_and_run();
    TEST_ASSERT_TRUE(fake_hal.motor_enabled);
}

#define DRIVE_C "firmware/src/epac_drive.c"

/* Programmer bugs trip EPAC_ASSERT: a NULL drive, config or result pointer. */
void test_programmer_bugs_assert(void)
{
    float v = 0.0f;
    epac_settings_t st;
    epac_drive_status_t snap;
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_init(NULL, &cfg, &dcfg, NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_node_init(&dut, NULL, &dcfg, NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_node_init(&dut, &cfg, NULL, NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_command(NULL, EPAC_DRIVE_CMD_ENABLE));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_set_velocity(NULL, 0.0f, 0.0f));
    EXPECT_EPAC_ASSERT(DRIVE_C, epac_drive_settings(NULL, &st));
    EXPECT_EPAC_ASSERT(DRIVE_C, epac_drive_settings(&dut.drive, NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_param_read(NULL, EPAC_PARAM_K, &v));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_param_read(&dut.drive, EPAC_PARAM_K, NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_param_write(NULL, EPAC_PARAM_K, 1.0f, NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, epac_drive_status(NULL, &snap));
    EXPECT_EPAC_ASSERT(DRIVE_C, epac_drive_status(&dut.drive, NULL));
    epac_drive_events_t ev = 0u;
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_tick(NULL, &ev));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_tick(&dut.drive, NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_state(NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_fault(NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_node_id(NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_watchdog_on(NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_store_bad(NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_port(NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_store_boot(NULL));
}

/* The names summary.json and epac-sil print for each state and fault (the
 * value tables of State and FaultCode in firmware/protocol/epac.dbc), and "?" for a value outside the enum. */
void test_state_and_fault_names(void)
{
    TEST_ASSERT_EQUAL_STRING("SwitchOnDisabled", epac_drive_state_str(EPAC_STATE_SWITCH_ON_DISABLED));
    TEST_ASSERT_EQUAL_STRING("OperationEnabled", epac_drive_state_str(EPAC_STATE_OPERATION_ENABLED));
    TEST_ASSERT_EQUAL_STRING("QuickStopActive", epac_drive_state_str(EPAC_STATE_QUICK_STOP_ACTIVE));
    TEST_ASSERT_EQUAL_STRING("Fault", epac_drive_state_str(EPAC_STATE_FAULT));
    TEST_ASSERT_EQUAL_STRING("Stopping", epac_drive_state_str(EPAC_STATE_STOPPING));
    TEST_ASSERT_EQUAL_STRING("?", epac_drive_state_str((epac_drive_state_t)5));
    TEST_ASSERT_EQUAL_STRING("None", epac_drive_fault_str(EPAC_FAULT_NONE));
    TEST_ASSERT_EQUAL_STRING("Watchdog", epac_drive_fault_str(EPAC_FAULT_WATCHDOG));
    TEST_ASSERT_EQUAL_STRING("Sensor", epac_drive_fault_str(EPAC_FAULT_SENSOR));
    TEST_ASSERT_EQUAL_STRING("Actuator", epac_drive_fault_str(EPAC_FAULT_ACTUATOR));
    TEST_ASSERT_EQUAL_STRING("Diverged", epac_drive_fault_str(EPAC_FAULT_DIVERGED));
    TEST_ASSERT_EQUAL_STRING("Config", epac_drive_fault_str(EPAC_FAULT_CONFIG));
    TEST_ASSERT_EQUAL_STRING("Overspeed", epac_drive_fault_str(EPAC_FAULT_OVERSPEED));
    TEST_ASSERT_EQUAL_STRING("TravelLimit", epac_drive_fault_str(EPAC_FAULT_TRAVEL_LIMIT));
    TEST_ASSERT_EQUAL_STRING("?", epac_drive_fault_str((epac_fault_t)8));
}

/* What each command returns in each state (direct API): a repeated Enable
 * or Disable and a ClearFault with nothing to clear are fine, a ClearFault
 * while enabled is refused and leaves the drive enabled. */
void test_command_results_in_every_state(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_DISABLE));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_CLEAR_FAULT));
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_ENABLE));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_ENABLE));
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_CLEAR_FAULT));
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_EMERGENCY_STOP));
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_QUICK_STOP_ACTIVE, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_ENABLE));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_DISABLE));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_CLEAR_FAULT));
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, dut.drive.state);
    /* over the bus the same commands are accepted frames */
    const uint32_t accepted = dut.proto.counters.rx_accepted;
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_EMERGENCY_STOP_CHOICE);
    tick();
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    tick();
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_UINT32(accepted + 3u, dut.proto.counters.rx_accepted);
    TEST_ASSERT_EQUAL_UINT32(0u, dut.proto.counters.rx_rejected);
}

/* After an Enable it takes exactly EPAC_SENSOR_FAULT_TICKS failed reads in
 * a row to fault: one fewer does not. */
void test_enable_restarts_the_sensor_fault_count(void)
{
    dcfg.watchdog_ms = 0u;
    reinit();
    for (int round = 0; round < 2; round++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_ENABLE));
        fake_hal.encoder_status = EPAC_ERR_SENSOR;
        for (uint32_t n = 0; n + 1u < EPAC_SENSOR_FAULT_TICKS; n++) {
            tick();
            TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
        }
        if (round == 0) {   /* stop short, disable, and start again */
            TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_DISABLE));
            fake_hal.encoder_status = EPAC_OK;
            tick();
            continue;
        }
        tick();
        TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
        TEST_ASSERT_EQUAL_INT(EPAC_FAULT_SENSOR, dut.drive.fault);
    }
}

/* Four failed reads, then a read that works but a force the driver refuses:
 * the fault is the actuator's, not the sensor's. */
void test_actuator_refusal_after_sensor_errors_is_an_actuator_fault(void)
{
    dcfg.watchdog_ms = 0u;
    reinit();
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_ENABLE));
    fake_hal.encoder_status = EPAC_ERR_SENSOR;
    ticks((int)EPAC_SENSOR_FAULT_TICKS - 1);
    fake_hal.encoder_status = EPAC_OK;
    fake_hal.motor_status = EPAC_ERR_ACTUATOR;
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_ACTUATOR, dut.drive.fault);
}

/* A port whose timer ticks every 1.5 ms: elapsed times jump past the exact
 * 100 ms, and the watchdog and the heartbeat still come at the first tick at
 * or after it. */
void test_uneven_ticks_watchdog_and_heartbeat(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_ENABLE));
    uint32_t hb = 0u;
    for (int n = 0; n < 200; n++) {   /* 300 ms */
        (void)epac_node_tick(&dut);
        if (dut.drive.counters.heartbeats != hb) {
            hb = dut.drive.counters.heartbeats;
        }
        if (fake_hal.clock_us < 100000u) {
            TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
        }
        fake_hal.clock_us += 1500u;
    }
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_WATCHDOG, dut.drive.fault);
    TEST_ASSERT_EQUAL_UINT32(3u, hb);   /* at 0, 100.5 and 201 ms (300 ms is past the end) */
}

/* watchdog_ms = 1, the smallest on: it trips 1 ms after the last
 * set-point; and it counts only while enabled. */
void test_watchdog_of_1_ms_and_only_while_enabled(void)
{
    dcfg.watchdog_ms = 1u;
    reinit();
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_ENABLE));
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_WATCHDOG, dut.drive.fault);
    TEST_ASSERT_EQUAL_UINT32(1u, dut.drive.counters.watchdog_trips);
    ticks(50);   /* faulted: nothing more to trip */
    TEST_ASSERT_EQUAL_UINT32(1u, dut.drive.counters.watchdog_trips);
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_EMERGENCY_STOP_CHOICE);
    ticks(50);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_QUICK_STOP_ACTIVE, dut.drive.state);
    TEST_ASSERT_EQUAL_UINT32(1u, dut.drive.counters.watchdog_trips);
}

/* The clock runs while a tick runs (the STM32F405's TIM5 does): an Enable
 * and a SetVelocity in one tick stamp the watchdog later than the tick's
 * first clock read.  With a slow tick (50 us per read) and the clock
 * wrapping through 2^32 meanwhile, streaming at the control rate keeps the
 * drive enabled; silence trips the watchdog in the 100th tick, and the
 * heartbeat keeps its 100-tick period. */
void test_watchdog_and_heartbeat_with_a_clock_that_runs_during_the_tick(void)
{
    /* each tick starts on the period's grid, and the clock runs on while
     * it runs (three reads of 50 us) */
    uint32_t start_us = 0xFFFF0000u;   /* wraps after some 65 ticks */
    fake_hal.clock_step_us = 50u;
    fake_hal.velocity_m_per_s = 0.5f;
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    send_setvel(0.5f, 0.0f);
    fake_hal.clock_us = start_us;
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    const uint32_t hb0 = count_tx(EPAC_CMD_HEARTBEAT);
    for (int n = 0; n < 1000; n++) {
        send_setvel(0.5f, 0.0f);
        start_us += TICK_US;
        fake_hal.clock_us = start_us;
        tick();
        TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    }
    TEST_ASSERT_TRUE(fake_hal.clock_us < 0xFFFF0000u);   /* it wrapped */
    TEST_ASSERT_EQUAL_UINT32(0u, dut.drive.counters.watchdog_trips);
    TEST_ASSERT_EQUAL_UINT32(10u, count_tx(EPAC_CMD_HEARTBEAT) - hb0);
    int n = 0;
    while (dut.drive.state == EPAC_STATE_OPERATION_ENABLED && n < 1000) {
        start_us += TICK_US;
        fake_hal.clock_us = start_us;
        tick();
        n++;
    }
    TEST_ASSERT_EQUAL_INT(100, n);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_WATCHDOG, dut.drive.fault);
    TEST_ASSERT_EQUAL_UINT32(1u, dut.drive.counters.watchdog_trips);
}

/* epac_drive_estimates: the robust mode's θ̂ and box as its compensator
 * holds them, enabled and adapting or not; nothing in the other modes (the
 * output left as it was). */
void test_estimates_read_only_in_the_robust_mode(void)
{
    epac_robust_estimates_t e;
    memset(&e, 0x5a, sizeof(e));
    const epac_robust_estimates_t untouched = e;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_ENABLE));
    for (int n = 0; n < 200; n++) {
        fake_hal.velocity_m_per_s = 0.5f;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_set_velocity(&dut.drive, 0.6f, 0.0f));
        tick();
    }
    const bool robust = (EPAC_DRIVE_TEST_MODE == EPAC_MODE_ROBUST);
    TEST_ASSERT_EQUAL_INT(robust, epac_drive_estimates(&dut.drive, &e));
    if (!robust) {
        TEST_ASSERT_EQUAL_MEMORY(&untouched, &e, sizeof(e));
        return;
    }
    epac_robust_estimates_t want;
    epac_robust_estimates_f32(&dut.drive.app.comp.robust, &want);
    TEST_ASSERT_EQUAL_MEMORY(&want, &e, sizeof(e));
    for (int i = 0; i < EPAC_ROB_NPAR; i++) {
        TEST_ASSERT_TRUE(e.lo[i] > 0.0f && e.lo[i] <= e.theta[i] && e.theta[i] <= e.hi[i]);
    }
}

/* The drive's tick alone (no node) says what the bus is to report and
 * sends nothing: the first tick a heartbeat and the sample of tick 0; a
 * tick without anything due no event; a state change a heartbeat at once,
 * with StateChanged; a port in trouble PortAlarm and a PortStatus with the
 * next heartbeat. */
void test_tick_alone_reports_events_and_sends_nothing(void)
{
    epac_drive_t *d = &dut.drive;
    epac_drive_events_t ev = 0xFFFFFFFFu;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_tick(d, &ev));
    TEST_ASSERT_EQUAL_UINT32(EPAC_DRIVE_EV_HEARTBEAT | EPAC_DRIVE_EV_TELEMETRY, ev);
    fake_hal.clock_us += TICK_US;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_tick(d, &ev));
    TEST_ASSERT_EQUAL_UINT32(0u, ev);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(d, EPAC_DRIVE_CMD_ENABLE));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_set_velocity(d, 0.0f, 0.0f));
    fake_hal.clock_us += TICK_US;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_tick(d, &ev));
    TEST_ASSERT_EQUAL_UINT32(EPAC_DRIVE_EV_HEARTBEAT | EPAC_DRIVE_EV_STATE_CHANGED, ev);
    fake_hal.port.can_error_passive = true;
    uint32_t n = 0u;
    do {
        fake_hal.clock_us += TICK_US;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_set_velocity(d, 0.0f, 0.0f));
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_tick(d, &ev));
        TEST_ASSERT_EQUAL_UINT32(0u, ev & EPAC_DRIVE_EV_STATE_CHANGED);
        n++;
    } while ((ev & EPAC_DRIVE_EV_HEARTBEAT) == 0u && n < 1000u);
    TEST_ASSERT_EQUAL_UINT32(EPAC_DRIVE_EV_PORT_ALARM | EPAC_DRIVE_EV_PORT_STATUS,
                             ev & (EPAC_DRIVE_EV_PORT_ALARM | EPAC_DRIVE_EV_PORT_STATUS));
    TEST_ASSERT_TRUE(epac_drive_port(d)->can_error_passive);
    TEST_ASSERT_EQUAL_UINT32(3u, d->counters.heartbeats);
    TEST_ASSERT_EQUAL_UINT32(1u, d->counters.port_reports);
    TEST_ASSERT_EQUAL_UINT32(0u, fake_hal.can_tx_count);   /* the drive knows no frames */
}

/* Saturated is an event of each tick whose force the limit clipped while
 * enabled, and of no tick while disabled. */
void test_tick_reports_saturation_only_while_enabled(void)
{
    fake_hal.force_limit_n = 1.0f;
    reinit();
    epac_drive_t *d = &dut.drive;
    epac_drive_events_t ev = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_set_velocity(d, 1.0f, 50.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_tick(d, &ev));
    TEST_ASSERT_EQUAL_UINT32(0u, ev & EPAC_DRIVE_EV_SATURATED);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(d, EPAC_DRIVE_CMD_ENABLE));
    for (int k = 0; k < 3; k++) {
        fake_hal.clock_us += TICK_US;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_set_velocity(d, 1.0f, 50.0f));
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_tick(d, &ev));
        TEST_ASSERT_EQUAL_UINT32(EPAC_DRIVE_EV_SATURATED, ev & EPAC_DRIVE_EV_SATURATED);
    }
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_starts_disabled_and_sends_heartbeat);
    RUN_TEST(test_tick_alone_reports_events_and_sends_nothing);
    RUN_TEST(test_tick_reports_saturation_only_while_enabled);
    RUN_TEST(test_enable_disable_cycle);
    RUN_TEST(test_emergency_stop_latches_until_cleared);
    RUN_TEST(test_broadcast_emergency_stop);
    RUN_TEST(test_watchdog_trips_and_force_is_zero_in_the_same_tick);
    RUN_TEST(test_watchdog_fed_only_by_set_velocity);
    RUN_TEST(test_watchdog_off);
    RUN_TEST(test_heartbeat_every_100_ms_with_counter);
    RUN_TEST(test_sensor_faults_fault_the_drive_after_5_periods);
    RUN_TEST(test_actuator_refusal_faults_the_drive);
    RUN_TEST(test_enable_restarts_the_watchdog);
    RUN_TEST(test_good_read_resets_the_sensor_fault_run);
    RUN_TEST(test_enable_resets_the_sensor_fault_run);
    RUN_TEST(test_direct_api_without_frames);
    RUN_TEST(test_heartbeat_at_once_on_every_state_change);
    RUN_TEST(test_power_stage_follows_the_state);
    RUN_TEST(test_power_stage_refusing_to_switch_on_faults_the_drive);
    RUN_TEST(test_programmer_bugs_assert);
    RUN_TEST(test_state_and_fault_names);
    RUN_TEST(test_command_results_in_every_state);
    RUN_TEST(test_enable_restarts_the_sensor_fault_count);
    RUN_TEST(test_actuator_refusal_after_sensor_errors_is_an_actuator_fault);
    RUN_TEST(test_uneven_ticks_watchdog_and_heartbeat);
    RUN_TEST(test_watchdog_of_1_ms_and_only_while_enabled);
    RUN_TEST(test_watchdog_and_heartbeat_with_a_clock_that_runs_during_the_tick);
    RUN_TEST(test_estimates_read_only_in_the_robust_mode);
    return UNITY_END();
}
