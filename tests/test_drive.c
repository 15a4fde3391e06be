/*
 * test_drive.c - the CAN drive in simulated time against the fake HAL: the
 * state machine, the watchdog, a table of bad frames (each rejected, counted,
 * flagged, never applied, the drive left safe), parameter access at the tick
 * boundary, version, heartbeat and telemetry timing, and the transmit
 * priorities; the power stage (epac_hal_motor_enable) following the state,
 * the port's status (PortStatus, the heartbeat's port alarm), and the
 * parameter store (ParamSave, ParamLoad, the load at init: all or nothing,
 * defaults when the record is bad, never written while enabled) against the
 * fake's RAM store.  Frames are built with the generated codec (epac_can.h), the
 * same one the firmware uses; test_codec_conformance.py holds that codec
 * against cantools in Python.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "unity.h"
#include "expect_assert.h"
#include "epac/epac_drive.h"
#include "epac/epac_pstore.h"
#include "epac/epac_version.h"
#include "epac_can.h"
#include "drive_check.h"
#include "fake_hal.h"
#include "status_fields_table.h"

#define TICK_US 1000u
#define NODE 5u
/* The compensator mode of every test (tests/test_drive_robust.c runs this
 * file unchanged in the robust mode). */
#ifndef EPAC_DRIVE_TEST_MODE
#define EPAC_DRIVE_TEST_MODE EPAC_MODE_ADAPTIVE
#endif
#define TOL_VALUE 1.0e-6f

void test_starts_disabled_and_sends_heartbeat(void);
void test_enable_disable_cycle(void);
void test_emergency_stop_latches_until_cleared(void);
void test_broadcast_emergency_stop(void);
void test_watchdog_trips_and_force_is_zero_in_the_same_tick(void);
void test_watchdog_fed_only_by_set_velocity(void);
void test_watchdog_off(void);
void test_bad_frames_rejected_counted_and_safe(void);
void test_other_nodes_and_extended_ids_are_ignored(void);
void test_param_read_and_write_at_tick_boundary(void);
void test_param_write_refusals(void);
void test_drive_param_telemetry_rate(void);
void test_version(void);
void test_heartbeat_every_100_ms_with_counter(void);
void test_telemetry_100_hz_shared_seq(void);
void test_heartbeat_not_starved_by_telemetry(void);
void test_tx_overflow_counted_and_flagged(void);
void test_sensor_faults_fault_the_drive_after_5_periods(void);
void test_actuator_refusal_faults_the_drive(void);
void test_random_frames_never_crash_or_drive_unsafely(void);
void test_regress_param_write_and_enable_in_one_tick(void);
void test_velocity_kind_written_over_can(void);
void test_regress_tiny_telemetry_rate_refused(void);
void test_enable_restarts_the_watchdog(void);
void test_good_read_resets_the_sensor_fault_run(void);
void test_enable_resets_the_sensor_fault_run(void);
void test_overspeed_faults_with_zero_force_in_that_tick(void);
void test_set_velocity_beyond_v_max_refused(void);
void test_status_snapshot_is_what_the_drive_does(void);
void test_direct_api_without_frames(void);
void test_random_traffic_stays_within_the_limits(void);
void test_heartbeat_at_once_on_every_state_change(void);
void test_power_stage_follows_the_state(void);
void test_power_stage_refusing_to_switch_on_faults_the_drive(void);
void test_port_status_follows_a_heartbeat_when_it_changed(void);
void test_port_alarm_flag(void);
void test_port_status_query(void);
void test_param_save_and_load_round_trip(void);
void test_param_store_never_written_while_enabled(void);
void test_boot_with_a_corrupt_record_keeps_the_defaults_and_says_so(void);
void test_boot_record_is_all_or_nothing(void);
void test_store_absent_empty_and_failing(void);
void test_programmer_bugs_assert(void);
void test_state_and_fault_names(void);
void test_command_results_in_every_state(void);
void test_enable_restarts_the_sensor_fault_count(void);
void test_actuator_refusal_after_sensor_errors_is_an_actuator_fault(void);
void test_divergence_faults_the_drive(void);
void test_snapshot_counters_and_flags(void);
void test_rx_frames_per_tick_bounded(void);
void test_uneven_ticks_watchdog_and_heartbeat(void);
void test_watchdog_of_1_ms_and_only_while_enabled(void);
void test_telemetry_phase_off_and_slow(void);
void test_heartbeat_flags_follow_saturation_and_freezing(void);
void test_drive_setting_write_keeps_the_application(void);
void test_write_that_cannot_be_applied_changes_nothing(void);
void test_init_refuses_a_port_limit_it_cannot_use(void);
void test_watchdog_and_heartbeat_with_a_clock_that_runs_during_the_tick(void);
void test_heartbeat_never_displaced_by_answers(void);
void test_negligible_gains_refused(void);
void test_unbuilt_compensator_faults_the_enabled_drive(void);
void test_telemetry_decimation_rounds_to_nearest(void);
void test_status_copy_writes_every_listed_field(void);


static epac_config_f32_t cfg;
static epac_drive_config_t dcfg;
static epac_drive_t drive;

static drive_check_t check;
static bool tick_clear_fault;   /* a ClearFault was injected for this tick */
static bool tick_estop;         /* an EmergencyStop was injected for this tick */

void setUp(void)
{
    fake_hal_reset();
    drive_check_init(&check);
    tick_clear_fault = false;
    tick_estop = false;
    epac_config_default_f32(&cfg);
    cfg.mode = EPAC_DRIVE_TEST_MODE;
    epac_drive_config_default(&dcfg);
    dcfg.node_id = NODE;
    /* the drive these tests were written for: stops that cut at once and
     * set-points used as they come (tests/test_drive_motion.c covers the
     * defaults' decelerating stops, a_max and the travel limits) */
    dcfg.stop_cat = EPAC_STOP_CAT0;
    dcfg.a_max_m_per_s2 = 0.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_init(&drive, &cfg, &dcfg, NULL));
}

void tearDown(void)
{
}

/* A frame for the drive's next tick; ClearFault and EmergencyStop for this
 * node or the broadcast are noted for the latch invariant. */
static void inject(const epac_can_frame_t *f)
{
    const unsigned node = (unsigned)(f->id >> 5);
    if ((f->id & 0x1Fu) == EPAC_CMD_COMMAND && f->dlc == 1u && f->flags == 0u &&
        (node == NODE || node == EPAC_NODE_BROADCAST)) {
        tick_clear_fault |= f->data[0] == EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE;
        tick_estop |= f->data[0] == EPAC_CAN_COMMAND_COMMAND_EMERGENCY_STOP_CHOICE;
    }
    fake_hal_can_inject(f);
    check.injected++;
}

/* One control period: the drive ticks, its invariants are checked
 * (tests/support/drive_check.h), then the clock moves by 1 ms. */
static void tick(void)
{
    (void)epac_drive_tick(&drive);
    const char *broken = drive_check_tick(&check, &drive, tick_clear_fault, tick_estop);
    TEST_ASSERT_TRUE_MESSAGE(broken == NULL, broken ? broken : "");
    tick_clear_fault = false;
    tick_estop = false;
    fake_hal.clock_us += TICK_US;
}

static void ticks(int n)
{
    for (int i = 0; i < n; i++) {
        tick();
    }
}

static epac_can_frame_t mk(unsigned node, unsigned cmd, uint8_t dlc)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = EPAC_CAN_ID(node, cmd);
    f.dlc = dlc;
    return f;
}

static void send_command(unsigned node, uint8_t command)
{
    epac_can_frame_t f = mk(node, EPAC_CMD_COMMAND, 1u);
    struct epac_can_command_t m = {.command = command};
    TEST_ASSERT_EQUAL_INT(1, epac_can_command_pack(f.data, &m, sizeof(f.data)));
    inject(&f);
}

static void send_setvel(float vd, float vd_dot)
{
    epac_can_frame_t f = mk(NODE, EPAC_CMD_SET_VELOCITY, 8u);
    struct epac_can_set_velocity_t m = {.vd = vd, .vd_dot = vd_dot};
    TEST_ASSERT_EQUAL_INT(8, epac_can_set_velocity_pack(f.data, &m, sizeof(f.data)));
    inject(&f);
}

static void send_param_write(uint8_t id, float value)
{
    epac_can_frame_t f = mk(NODE, EPAC_CMD_PARAM_WRITE, 8u);
    struct epac_can_param_write_t m = {.param_id = id, .value = value};
    TEST_ASSERT_EQUAL_INT(8, epac_can_param_write_pack(f.data, &m, sizeof(f.data)));
    inject(&f);
}

/* The last frame sent with cmd id `cmd` (within the fake's ring), or NULL. */
static const epac_can_frame_t *last_tx(unsigned cmd)
{
    const uint32_t n = fake_hal.can_tx_count;
    const uint32_t kept = (n < FAKE_HAL_CAN_TX_MAX) ? n : FAKE_HAL_CAN_TX_MAX;
    for (uint32_t k = 0; k < kept; k++) {
        const epac_can_frame_t *f = &fake_hal.can_tx[(n - 1u - k) % FAKE_HAL_CAN_TX_MAX];
        if (f->id == EPAC_CAN_ID(NODE, cmd)) {
            return f;
        }
    }
    return NULL;
}

static uint32_t count_tx(unsigned cmd)
{
    return fake_hal.can_tx_by_cmd[cmd];
}

static struct epac_can_heartbeat_t last_heartbeat(void)
{
    struct epac_can_heartbeat_t hb;
    const epac_can_frame_t *f = last_tx(EPAC_CMD_HEARTBEAT);
    TEST_ASSERT_NOT_NULL(f);
    TEST_ASSERT_EQUAL_INT(0, epac_can_heartbeat_unpack(&hb, f->data, f->dlc));
    return hb;
}

static struct epac_can_param_response_t last_response(void)
{
    struct epac_can_param_response_t r;
    const epac_can_frame_t *f = last_tx(EPAC_CMD_PARAM_RESPONSE);
    TEST_ASSERT_NOT_NULL(f);
    TEST_ASSERT_EQUAL_INT(0, epac_can_param_response_unpack(&r, f->data, f->dlc));
    return r;
}

static void enable_and_run(void)
{
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    send_setvel(1.0f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
}

void test_starts_disabled_and_sends_heartbeat(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_DRIVE_TEST_MODE, drive.app.comp.mode);
    fake_hal.velocity_m_per_s = 0.5f;
    send_setvel(2.0f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, drive.state);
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
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, drive.state);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_force_n);
    enable_and_run();   /* and again */
}

void test_emergency_stop_latches_until_cleared(void)
{
    fake_hal.velocity_m_per_s = 0.5f;
    enable_and_run();
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_EMERGENCY_STOP_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_QUICK_STOP_ACTIVE, drive.state);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_force_n);
    /* Enable and Disable do not leave the latch */
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_DISABLE_CHOICE);
    send_setvel(1.0f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_QUICK_STOP_ACTIVE, drive.state);
    TEST_ASSERT_EQUAL_UINT32(2u, drive.proto.counters.rej_state);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_force_n);
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, drive.state);
    enable_and_run();
}

void test_broadcast_emergency_stop(void)
{
    enable_and_run();
    send_command(EPAC_NODE_BROADCAST, EPAC_CAN_COMMAND_COMMAND_EMERGENCY_STOP_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_QUICK_STOP_ACTIVE, drive.state);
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
        TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
    }
    const uint32_t last_feed_us = drive.last_setvel_us;
    int n = 0;
    while (drive.state == EPAC_STATE_OPERATION_ENABLED && n < 1000) {
        TEST_ASSERT_TRUE(fabsf(fake_hal.last_force_n) > 0.0f);
        tick();
        n++;
    }
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_WATCHDOG, drive.fault);
    /* the 100th tick after the last feed: 100 ms, give or take what the
     * running clock adds within the ticks (under half a period) */
    TEST_ASSERT_EQUAL_INT(100, n);
    const uint32_t quiet_us = drive.now_us - last_feed_us;
    TEST_ASSERT_TRUE(quiet_us >= 100000u && quiet_us < 100000u + TICK_US / 2u);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_force_n);
    TEST_ASSERT_EQUAL_UINT32(1u, drive.counters.watchdog_trips);
    ticks(100);   /* the heartbeat reports it */
    const struct epac_can_heartbeat_t hb = last_heartbeat();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STATE_FAULT, hb.state);
    TEST_ASSERT_EQUAL_UINT8(EPAC_FAULT_WATCHDOG, hb.fault_code);
    /* a fault needs ClearFault; Enable alone is refused */
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, drive.state);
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
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_WATCHDOG, drive.fault);
}

void test_watchdog_off(void)
{
    dcfg.watchdog_ms = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_init(&drive, &cfg, &dcfg, NULL));
    enable_and_run();
    ticks(2000);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
    TEST_ASSERT_EQUAL_UINT8(0u, last_heartbeat().flag_watchdog_on);
}

/* ---- the table of bad frames ------------------------------------------------ */

typedef enum { REJ_DLC, REJ_UNKNOWN, REJ_NOT_FINITE, REJ_RANGE, REJ_STATE } rej_kind_t;

typedef struct {
    const char *what;
    epac_can_frame_t frame;
    rej_kind_t kind;
} bad_frame_t;

static uint32_t rej_count(rej_kind_t k)
{
    switch (k) {
    case REJ_DLC:        return drive.proto.counters.rej_dlc;
    case REJ_UNKNOWN:    return drive.proto.counters.rej_unknown;
    case REJ_NOT_FINITE: return drive.proto.counters.rej_not_finite;
    case REJ_RANGE:      return drive.proto.counters.rej_range;
    case REJ_STATE:      return drive.proto.counters.rej_state;
    }
    return 0u;
}

static epac_can_frame_t setvel_raw(float vd, float vd_dot, uint8_t dlc)
{
    epac_can_frame_t f = mk(NODE, EPAC_CMD_SET_VELOCITY, 8u);
    struct epac_can_set_velocity_t m = {.vd = vd, .vd_dot = vd_dot};
    (void)epac_can_set_velocity_pack(f.data, &m, sizeof(f.data));
    f.dlc = dlc;
    return f;
}

static epac_can_frame_t command_raw(uint8_t value, uint8_t dlc)
{
    epac_can_frame_t f = mk(NODE, EPAC_CMD_COMMAND, dlc);
    f.data[0] = value;
    return f;
}

static epac_can_frame_t pwrite_raw(uint8_t id, float value)
{
    epac_can_frame_t f = mk(NODE, EPAC_CMD_PARAM_WRITE, 8u);
    struct epac_can_param_write_t m = {.param_id = id, .value = value};
    (void)epac_can_param_write_pack(f.data, &m, sizeof(f.data));
    return f;
}

void test_bad_frames_rejected_counted_and_safe(void)
{
    epac_can_frame_t rtr = mk(NODE, EPAC_CMD_COMMAND, 1u);
    rtr.flags = EPAC_CAN_FLAG_RTR;
    epac_can_frame_t dlc9 = command_raw(1u, 9u);
    const bad_frame_t table[] = {
        {"Command DLC 0", command_raw(1u, 0u), REJ_DLC},
        {"Command DLC 2", command_raw(1u, 2u), REJ_DLC},
        {"DLC 9", dlc9, REJ_DLC},
        {"Command 0", command_raw(0u, 1u), REJ_UNKNOWN},
        {"Command 5", command_raw(5u, 1u), REJ_UNKNOWN},
        {"Command 255", command_raw(255u, 1u), REJ_UNKNOWN},
        {"SetVelocity DLC 7", setvel_raw(1.0f, 0.0f, 7u), REJ_DLC},
        {"SetVelocity NaN", setvel_raw(NAN, 0.0f, 8u), REJ_NOT_FINITE},
        {"SetVelocity Inf dot", setvel_raw(1.0f, INFINITY, 8u), REJ_NOT_FINITE},
        {"SetVelocity 100 m/s", setvel_raw(100.0f, 0.0f, 8u), REJ_RANGE},
        {"SetVelocity -1e6 m/s^2", setvel_raw(0.0f, -1.0e6f, 8u), REJ_RANGE},
        {"ParamRead DLC 2", mk(NODE, EPAC_CMD_PARAM_READ, 2u), REJ_DLC},
        {"ParamWrite DLC 5", mk(NODE, EPAC_CMD_PARAM_WRITE, 5u), REJ_DLC},
        {"ParamWrite unknown id", pwrite_raw(99u, 1.0f), REJ_UNKNOWN},
        {"ParamWrite while enabled", pwrite_raw(EPAC_PARAM_K, 50.0f), REJ_STATE},
        {"ParamWrite NaN while enabled", pwrite_raw(EPAC_PARAM_K, NAN), REJ_STATE},
        {"ParamWrite dt (read-only)", pwrite_raw(EPAC_PARAM_DT, 0.002f), REJ_STATE},
        {"VersionQuery DLC 1", mk(NODE, EPAC_CMD_VERSION_QUERY, 1u), REJ_DLC},
        {"RTR", rtr, REJ_UNKNOWN},
        {"our Heartbeat id from outside", mk(NODE, EPAC_CMD_HEARTBEAT, 8u), REJ_UNKNOWN},
        {"unused cmd id 31", mk(NODE, 31u, 8u), REJ_UNKNOWN},
        {"broadcast SetVelocity", mk(EPAC_NODE_BROADCAST, EPAC_CMD_SET_VELOCITY, 8u), REJ_UNKNOWN},
    };
    /* running, with a set-point in force: nothing bad may change it */
    fake_hal.velocity_m_per_s = 0.5f;
    enable_and_run();
    const epac_config_f32_t cfg_before = drive.app.cfg;
    for (size_t i = 0; i < sizeof(table) / sizeof(table[0]); i++) {
        send_setvel(1.0f, 0.0f);   /* keep the watchdog fed */
        tick();
        const uint32_t rejected = drive.proto.counters.rx_rejected;
        const uint32_t kind = rej_count(table[i].kind);
        inject(&table[i].frame);
        tick();
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(rejected + 1u, drive.proto.counters.rx_rejected, table[i].what);
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(kind + 1u, rej_count(table[i].kind), table[i].what);
        TEST_ASSERT_EQUAL_INT_MESSAGE(EPAC_STATE_OPERATION_ENABLED, drive.state, table[i].what);
        TEST_ASSERT_FLOAT_WITHIN_MESSAGE(TOL_VALUE, 1.0f, drive.app.sp.cmd_vd_m_per_s, table[i].what);
        TEST_ASSERT_EQUAL_MEMORY_MESSAGE(&cfg_before, &drive.app.cfg, sizeof(cfg_before), table[i].what);
        TEST_ASSERT_TRUE_MESSAGE(isfinite(fake_hal.last_force_n), table[i].what);
    }
    /* parameter writes while enabled: refused in this state */
    send_setvel(1.0f, 0.0f);
    send_param_write(EPAC_PARAM_K, 50.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_REFUSED_IN_STATE, last_response().status);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 100.0f, drive.app.cfg.gains.k_per_s);
    /* the next heartbeat reports it: flag and count */
    for (int n = 0; n < 100; n++) {
        send_setvel(1.0f, 0.0f);
        tick();
    }
    const struct epac_can_heartbeat_t hb = last_heartbeat();
    TEST_ASSERT_EQUAL_UINT32(sizeof(table) / sizeof(table[0]) + 1u, hb.rx_error_count);
    TEST_ASSERT_EQUAL_UINT8(1u, hb.flag_rx_rejected);
}

void test_other_nodes_and_extended_ids_are_ignored(void)
{
    epac_can_frame_t other = mk(NODE + 1u, EPAC_CMD_COMMAND, 1u);
    other.data[0] = EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE;
    epac_can_frame_t ext = other;
    ext.id = EPAC_CAN_ID(NODE, EPAC_CMD_COMMAND);
    ext.flags = EPAC_CAN_FLAG_EXT;       /* same number, extended: not ours */
    epac_can_frame_t err = mk(0u, 0u, 8u);
    err.flags = EPAC_CAN_FLAG_ERR;
    inject(&other);
    inject(&ext);
    inject(&err);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, drive.state);
    TEST_ASSERT_EQUAL_UINT32(2u, drive.proto.counters.rx_ignored);
    TEST_ASSERT_EQUAL_UINT32(1u, drive.proto.counters.rx_error_frames);
    TEST_ASSERT_EQUAL_UINT32(0u, drive.proto.counters.rx_rejected);
}

void test_param_read_and_write_at_tick_boundary(void)
{
    epac_can_frame_t rd = mk(NODE, EPAC_CMD_PARAM_READ, 1u);
    rd.data[0] = EPAC_PARAM_SIGMA0;
    inject(&rd);
    tick();
    struct epac_can_param_response_t r = last_response();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OK, r.status);
    TEST_ASSERT_EQUAL_UINT8(EPAC_CAN_PARAM_RESPONSE_OP_READ_CHOICE, r.op);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 100.0f, r.value);

    send_param_write(EPAC_PARAM_K, 50.0f);
    tick();
    r = last_response();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OK, r.status);
    TEST_ASSERT_EQUAL_UINT8(EPAC_PARAM_K, r.param_id);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 50.0f, r.value);
    /* in force in the compensator that runs next: its controller gain */
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 50.0f, drive.app.comp.controller.k_per_s);
    TEST_ASSERT_EQUAL_UINT32(1u, drive.counters.param_writes);
    /* and the ko_sign switch is a parameter like the others */
    send_param_write(EPAC_PARAM_KO_SIGN, -1.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OK, last_response().status);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, -1.0f, drive.app.cfg.gains.ko_sign);
}

void test_param_write_refusals(void)
{
    epac_can_frame_t rd = mk(NODE, EPAC_CMD_PARAM_READ, 1u);
    rd.data[0] = 200u;
    inject(&rd);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_UNKNOWN_ID, last_response().status);
    send_param_write(EPAC_PARAM_DT, 0.002f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_READ_ONLY, last_response().status);
    const uint32_t not_finite = drive.proto.counters.rej_not_finite;
    const uint32_t range = drive.proto.counters.rej_range;
    send_param_write(EPAC_PARAM_K, NAN);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, last_response().status);
    TEST_ASSERT_EQUAL_UINT32(not_finite + 1u, drive.proto.counters.rej_not_finite);
    send_param_write(EPAC_PARAM_SIGMA0, -1.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, last_response().status);
    send_param_write(EPAC_PARAM_FS, 10.0f);   /* f_M < f_m */
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, last_response().status);
    TEST_ASSERT_EQUAL_UINT32(range + 2u, drive.proto.counters.rej_range);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 100.0f, drive.app.cfg.model.sigma0_n_per_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 200.0f, drive.app.cfg.model.fs_n);
    send_param_write(EPAC_PARAM_L2, 1.5f);   /* A - Lc not Hurwitz */
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, last_response().status);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.6667f, last_response().value);   /* value in force */
    send_param_write(EPAC_PARAM_WATCHDOG_MS, 12.5f);   /* not whole ms */
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, last_response().status);
    send_param_write(EPAC_PARAM_TELEMETRY_HZ, 5000.0f);   /* above the control rate */
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, last_response().status);
    ticks(100);   /* the next heartbeat carries the refusal flag */
    TEST_ASSERT_EQUAL_UINT8(1u, last_heartbeat().flag_param_refused);
    ticks(100);   /* and the one after it is clean again */
    TEST_ASSERT_EQUAL_UINT8(0u, last_heartbeat().flag_param_refused);
}

void test_drive_param_telemetry_rate(void)
{
    send_param_write(EPAC_PARAM_TELEMETRY_HZ, 1000.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OK, last_response().status);
    const uint32_t before = count_tx(EPAC_CMD_TELEMETRY_A);
    ticks(100);
    TEST_ASSERT_EQUAL_UINT32(100u, count_tx(EPAC_CMD_TELEMETRY_A) - before);
    send_param_write(EPAC_PARAM_TELEMETRY_HZ, 0.0f);   /* off */
    tick();
    const uint32_t off = count_tx(EPAC_CMD_TELEMETRY_A);
    ticks(100);
    TEST_ASSERT_EQUAL_UINT32(off, count_tx(EPAC_CMD_TELEMETRY_A));
}

void test_version(void)
{
    epac_can_frame_t q = mk(NODE, EPAC_CMD_VERSION_QUERY, 0u);
    inject(&q);
    tick();
    const epac_can_frame_t *f = last_tx(EPAC_CMD_VERSION);
    TEST_ASSERT_NOT_NULL(f);
    struct epac_can_version_t v;
    TEST_ASSERT_EQUAL_INT(0, epac_can_version_unpack(&v, f->data, f->dlc));
    TEST_ASSERT_EQUAL_UINT8(NODE, v.node_id);
    TEST_ASSERT_EQUAL_UINT8(EPAC_PROTOCOL_VERSION, v.protocol_version);
    TEST_ASSERT_EQUAL_UINT8(EPAC_FW_VERSION_MAJOR, v.fw_major);
    TEST_ASSERT_EQUAL_UINT8(EPAC_FW_VERSION_MINOR, v.fw_minor);
    TEST_ASSERT_EQUAL_UINT8(EPAC_FW_VERSION_PATCH, v.fw_patch);
    TEST_ASSERT_EQUAL_UINT16(0x4550u, v.device_type);
}

void test_heartbeat_every_100_ms_with_counter(void)
{
    ticks(1000);   /* t = 0 ... 0.999 s */
    TEST_ASSERT_EQUAL_UINT32(10u, count_tx(EPAC_CMD_HEARTBEAT));
    TEST_ASSERT_EQUAL_UINT8(9u, last_heartbeat().counter);
}

void test_telemetry_100_hz_shared_seq(void)
{
    fake_hal.velocity_m_per_s = 0.25f;
    ticks(1000);
    TEST_ASSERT_EQUAL_UINT32(100u, count_tx(EPAC_CMD_TELEMETRY_A));
    TEST_ASSERT_EQUAL_UINT32(100u, count_tx(EPAC_CMD_TELEMETRY_B));
    TEST_ASSERT_EQUAL_UINT32(100u, count_tx(EPAC_CMD_TELEMETRY_C));
    /* A, B and C of one sample carry one Seq; consecutive samples count up */
    int expected = -1;
    TEST_ASSERT_TRUE(fake_hal.can_tx_count + 1u < FAKE_HAL_CAN_TX_MAX);   /* all in the ring */
    for (uint32_t i = 0; i + 1u < fake_hal.can_tx_count; i++) {
        const epac_can_frame_t *f = &fake_hal.can_tx[i];
        if (f->id == EPAC_CAN_ID(NODE, EPAC_CMD_TELEMETRY_A)) {
            struct epac_can_telemetry_a_t a;
            TEST_ASSERT_EQUAL_INT(0, epac_can_telemetry_a_unpack(&a, f->data, f->dlc));
            if (expected >= 0) {
                TEST_ASSERT_EQUAL_UINT8((uint8_t)expected, a.seq);
            }
            expected = (a.seq + 1) & 0xFF;
            TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.25f, a.v);
            const epac_can_frame_t *b = &fake_hal.can_tx[i + 1u];
            TEST_ASSERT_EQUAL_HEX32(EPAC_CAN_ID(NODE, EPAC_CMD_TELEMETRY_B), b->id);
            TEST_ASSERT_EQUAL_UINT8(a.seq, b->data[0]);
        }
    }
}

/* The HAL takes one frame every 4th tick (0.25 frames/ms) while telemetry
 * alone needs 0.3: telemetry piles up and overflows, yet every heartbeat
 * still goes out, at most 4 ms late. */
void test_heartbeat_not_starved_by_telemetry(void)
{
    for (int n = 0; n < 1000; n++) {
        fake_hal.can_tx_budget = (n % 4 == 0) ? 1 : 0;
        tick();
    }
    TEST_ASSERT_EQUAL_UINT32(10u, count_tx(EPAC_CMD_HEARTBEAT));
    TEST_ASSERT_TRUE(drive.txq.overflow > 0u);       /* telemetry did pile up */
    TEST_ASSERT_TRUE(count_tx(EPAC_CMD_TELEMETRY_A) > 0u);
}

void test_tx_overflow_counted_and_flagged(void)
{
    fake_hal.can_tx_budget = 0;   /* the bus is gone */
    ticks(300);                   /* 30 telemetry samples = 90 frames > 16 */
    TEST_ASSERT_TRUE(drive.txq.overflow > 0u);
    fake_hal.can_tx_budget = -1;
    ticks(100);
    const struct epac_can_heartbeat_t hb = last_heartbeat();
    TEST_ASSERT_EQUAL_UINT16((uint16_t)drive.txq.overflow, hb.tx_overflow_count);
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
        TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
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
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_SENSOR, drive.fault);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_force_n);
}

void test_actuator_refusal_faults_the_drive(void)
{
    enable_and_run();
    fake_hal.motor_status = EPAC_ERR_ACTUATOR;
    send_setvel(1.0f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_ACTUATOR, drive.fault);
    /* ClearFault brings it back to SwitchOnDisabled */
    fake_hal.motor_status = EPAC_OK;
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_NONE, drive.fault);
}

/* 20 000 random frames (random command ids for this node, the broadcast
 * and other nodes, random DLC 0..15, flags and payload bytes), several per
 * tick: the drive never crashes (this also runs under ASan/UBSan), its
 * state is always one of the four, the force is always finite and is 0 N
 * in every state but OperationEnabled, and every frame is accounted for. */
#define FUZZ_FRAMES 20000u
static uint32_t fuzz_state = 12345u;
static uint32_t fuzz_next(void)
{
    fuzz_state = fuzz_state * 1664525u + 1013904223u;   /* LCG (Numerical Recipes) */
    return fuzz_state >> 8;
}

void test_random_frames_never_crash_or_drive_unsafely(void)
{
    fake_hal.velocity_m_per_s = 0.3f;
    uint32_t injected = 0u;
    while (injected < FUZZ_FRAMES) {
        const uint32_t burst = 1u + fuzz_next() % 6u;
        for (uint32_t k = 0; k < burst; k++) {
            epac_can_frame_t f;
            memset(&f, 0, sizeof(f));
            const uint32_t pick = fuzz_next() % 8u;
            const unsigned node = (pick < 5u) ? NODE : (pick == 5u) ? EPAC_NODE_BROADCAST
                                                                    : (unsigned)(fuzz_next() % 64u);
            f.id = EPAC_CAN_ID(node, fuzz_next() % 32u);
            f.dlc = (uint8_t)(fuzz_next() % 16u);
            f.flags = (uint8_t)((fuzz_next() % 10u == 0u) ? (fuzz_next() % 8u) : 0u);
            for (unsigned b = 0; b < 8u; b++) {
                f.data[b] = (uint8_t)fuzz_next();
            }
            inject(&f);
            injected++;
        }
        tick();
        TEST_ASSERT_TRUE(drive.state <= EPAC_STATE_FAULT);
        TEST_ASSERT_TRUE(isfinite(fake_hal.last_force_n));
        if (drive.state != EPAC_STATE_OPERATION_ENABLED) {
            TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_force_n);
        }
    }
    const epac_proto_counters_t *c = &drive.proto.counters;
    TEST_ASSERT_EQUAL_UINT32(injected, c->rx_frames);
    TEST_ASSERT_EQUAL_UINT32(c->rx_frames, c->rx_accepted + c->rx_rejected + c->rx_ignored +
                                               c->rx_error_frames);
    TEST_ASSERT_EQUAL_UINT32(c->rx_rejected, c->rej_dlc + c->rej_unknown + c->rej_not_finite +
                                                 c->rej_range + c->rej_state);
    TEST_ASSERT_TRUE(c->rx_rejected > FUZZ_FRAMES / 4u);   /* most random frames are bad */
    TEST_ASSERT_TRUE(c->rx_accepted > 0u);                  /* and some are valid */
}

/* Issue 7 A1: a ParamWrite and an Enable handled in the same tick.  The
 * drive must either drive (state OperationEnabled and a force) or say it is
 * not enabled; it must never report OperationEnabled while commanding 0 N. */
void test_regress_param_write_and_enable_in_one_tick(void)
{
    fake_hal.velocity_m_per_s = 0.0f;
    send_param_write(EPAC_PARAM_K, 50.0f);
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    send_setvel(1.0f, 0.0f);
    tick();
    for (int n = 0; n < 20; n++) {
        send_setvel(1.0f, 0.0f);
        tick();
        TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
        TEST_ASSERT_TRUE(drive.app.enabled);
        TEST_ASSERT_TRUE(fabsf(fake_hal.last_force_n) > 1.0f);
    }
}

/* rob_vel_avg over CAN, in the tick of an Enable (written while disabled,
 * as every compensator parameter): 2 (auto) takes the port's kind at once,
 * 0 and 1 override it, 3 is refused and changes nothing; written while
 * enabled it is refused in that state.  ParamRead reports the setting in
 * force, as for force_max's merge with the port's limit: what the port
 * said (1), which is also what ParamSave stores. */
void test_velocity_kind_written_over_can(void)
{
    fake_hal.velocity_is_mean = true;
    fake_hal.velocity_m_per_s = 0.0f;
    static const struct {
        float value;
        uint8_t status;
        bool mean;
    } steps[] = {
        {0.0f, EPAC_PSTATUS_OK, false},
        {2.0f, EPAC_PSTATUS_OK, true},
        {3.0f, EPAC_PSTATUS_OUT_OF_RANGE, true},
        {1.0f, EPAC_PSTATUS_OK, true},
    };
    for (size_t i = 0; i < sizeof(steps) / sizeof(steps[0]); i++) {
        send_param_write(EPAC_PARAM_ROB_VEL_AVG, steps[i].value);
        send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
        send_setvel(0.5f, 0.0f);
        tick();
        TEST_ASSERT_EQUAL_UINT8(steps[i].status, last_response().status);
        TEST_ASSERT_EQUAL_INT(steps[i].mean, drive.app.comp.robust.vel_avg);
        TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
        /* while enabled: refused, and the running compensator keeps its kind */
        send_param_write(EPAC_PARAM_ROB_VEL_AVG, steps[i].mean ? 0.0f : 1.0f);
        send_setvel(0.5f, 0.0f);
        tick();
        TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_REFUSED_IN_STATE, last_response().status);
        TEST_ASSERT_EQUAL_INT(steps[i].mean, drive.app.comp.robust.vel_avg);
        send_command(NODE, EPAC_CAN_COMMAND_COMMAND_DISABLE_CHOICE);
        tick();
    }
    send_param_write(EPAC_PARAM_ROB_VEL_AVG, 2.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OK, last_response().status);
    epac_can_frame_t rd = mk(NODE, EPAC_CMD_PARAM_READ, 1u);
    rd.data[0] = EPAC_PARAM_ROB_VEL_AVG;
    inject(&rd);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OK, last_response().status);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 1.0f, last_response().value);
    TEST_ASSERT_TRUE(drive.app.comp.robust.vel_avg);
}

/* Issue 7 A2: telemetry_hz so small that its tick count overflows uint32 is
 * refused, by ParamWrite and at init alike. */
void test_regress_tiny_telemetry_rate_refused(void)
{
    const float tiny[] = {1.0e-40f, 2.0e-7f, 1.0e-9f};
    for (size_t i = 0; i < sizeof(tiny) / sizeof(tiny[0]); i++) {
        send_param_write(EPAC_PARAM_TELEMETRY_HZ, tiny[i]);
        tick();
        TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, last_response().status);
        epac_drive_config_t d2 = dcfg;
        d2.telemetry_hz = tiny[i];
        epac_drive_t other;
        TEST_ASSERT_TRUE(epac_drive_init(&other, &cfg, &d2, NULL) != EPAC_OK);
    }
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
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
    ticks(99);    /* the last of these ticks is 99 ms after the Enable's */
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
    tick();       /* 100 ms */
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_WATCHDOG, drive.fault);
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
        TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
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
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
    fake_hal.encoder_status = EPAC_OK;
    send_setvel(1.0f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
}

/* |v| beyond 1.25 v_max: Fault(Overspeed), and that very tick commands 0 N;
 * just below it the drive still drives. */
void test_overspeed_faults_with_zero_force_in_that_tick(void)
{
    cfg.v_max_m_per_s = 20.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_init(&drive, &cfg, &dcfg, NULL));
    fake_hal.velocity_m_per_s = 24.9f;
    enable_and_run();
    TEST_ASSERT_TRUE(fabsf(fake_hal.last_cmd_n) > 1.0f);
    fake_hal.velocity_m_per_s = -25.1f;
    send_setvel(1.0f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_OVERSPEED, drive.fault);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_cmd_n);
    TEST_ASSERT_EQUAL_UINT32(1u, drive.app.counters.overspeed);
    ticks(100);
    TEST_ASSERT_EQUAL_UINT8(EPAC_FAULT_OVERSPEED, last_heartbeat().fault_code);
}

/* A SetVelocity beyond v_max (inside the DBC's range) is refused and
 * counted as out of range; it neither changes v_d nor feeds the watchdog. */
void test_set_velocity_beyond_v_max_refused(void)
{
    cfg.v_max_m_per_s = 20.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_init(&drive, &cfg, &dcfg, NULL));
    enable_and_run();
    const uint32_t range = drive.proto.counters.rej_range;
    for (int n = 0; n < 150; n++) {
        send_setvel(20.5f, 0.0f);
        tick();
    }
    TEST_ASSERT_EQUAL_UINT32(range + 150u, drive.proto.counters.rej_range);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 1.0f, drive.app.sp.cmd_vd_m_per_s);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_WATCHDOG, drive.fault);
}

/* The snapshot reports what the drive does, tick by tick. */
void test_status_snapshot_is_what_the_drive_does(void)
{
    fake_hal.velocity_m_per_s = 0.4f;
    enable_and_run();
    for (int n = 0; n < 50; n++) {
        send_setvel(1.0f, 2.0f);
        tick();
        epac_drive_status_t st;
        epac_drive_status(&drive, &st);
        TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, st.state);
        TEST_ASSERT_FLOAT_WITHIN(0.0f, fake_hal.last_cmd_n, st.u_n);
        TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.4f, st.v_m_per_s);
        TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 1.0f, st.vd_m_per_s);
        TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 2.0f, st.vd_dot_m_per_s2);
        TEST_ASSERT_FLOAT_WITHIN(0.0f, drive.app.comp.out.alpha_hat, st.alpha_hat);
        TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.4f - st.vhat_m_per_s, st.e_o_m_per_s);
        TEST_ASSERT_EQUAL_UINT32(drive.tick_count, st.tick_count);
    }
}

/* A port without CAN drives through the API; the watchdog still holds. */
void test_direct_api_without_frames(void)
{
    fake_hal.velocity_m_per_s = 0.3f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&drive, EPAC_DRIVE_CMD_ENABLE));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_set_velocity(&drive, 1.0f, 0.0f));
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
    TEST_ASSERT_TRUE(fabsf(fake_hal.last_cmd_n) > 1.0f);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_FINITE, epac_drive_set_velocity(&drive, NAN, 0.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_drive_command(&drive, (epac_drive_cmd_t)9));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE,
                          epac_drive_param_write(&drive, EPAC_PARAM_K, 50.0f, NULL));
    epac_param_id_t bad = EPAC_PARAM_NONE;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_READ_ONLY,
                          epac_drive_param_write(&drive, EPAC_PARAM_DT, 0.002f, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&drive, EPAC_DRIVE_CMD_DISABLE));
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_UNSTABLE,
                          epac_drive_param_write(&drive, EPAC_PARAM_GAMMA, 1.0e6f, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_GAMMA, bad);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE,
                          epac_drive_param_write(&drive, EPAC_PARAM_TELEMETRY_HZ, 1.0e-40f, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_TELEMETRY_HZ, bad);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_write(&drive, EPAC_PARAM_K, 50.0f, &bad));
    float v = 0.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_read(&drive, EPAC_PARAM_K, &v));
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 50.0f, v);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_UNKNOWN_PARAM, epac_drive_param_read(&drive, (epac_param_id_t)99, &v));
}

/* Issue 11, defect 5: random standard-id frames at the bus's full rate
 * (cangen style: random id, DLC and payload; 8 frames per 1 ms tick, about
 * what 1 Mbit/s carries) against the default drive, driving a simple plant
 * (10 kg, 50 N Coulomb friction).  The drive must move only within its
 * limits: |u| <= force_max (500 N), every set-point in use within v_max
 * (2 m/s), and |v| never far past the overspeed trip at 1.25 v_max. */
void test_random_traffic_stays_within_the_limits(void)
{
    epac_config_default_f32(&cfg);   /* the flashed drive's defaults */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_init(&drive, &cfg, &dcfg, NULL));
    const float fmax = drive.app.cfg.force_max_n;
    const float vmax = drive.app.cfg.v_max_m_per_s;
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 500.0f, fmax);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 2.0f, vmax);
    float v = 0.0f;
    float v_peak = 0.0f;
    float u_peak = 0.0f;
    uint32_t enabled_ticks = 0u;
    for (int n = 0; n < 30000; n++) {
        for (int k = 0; k < 8; k++) {
            epac_can_frame_t f;
            memset(&f, 0, sizeof(f));
            const uint32_t r = fuzz_next();
            /* half of them aimed at this node (random cmd id), half anywhere */
            f.id = (r & 1u) ? EPAC_CAN_ID(NODE, (r >> 1) & 0x1Fu) : ((r >> 1) & 0x7FFu);
            f.dlc = (uint8_t)(fuzz_next() % 9u);
            for (unsigned b = 0; b < f.dlc; b++) {
                f.data[b] = (uint8_t)fuzz_next();
            }
            if ((f.id & 0x1Fu) == EPAC_CMD_SET_VELOCITY && (fuzz_next() % 4u) == 0u) {
                /* a share of well-formed set-points, some beyond the limit */
                const struct epac_can_set_velocity_t m = {
                    .vd = 4.0f * ((float)(fuzz_next() % 2001u) / 1000.0f - 1.0f),
                    .vd_dot = 50.0f * ((float)(fuzz_next() % 2001u) / 1000.0f - 1.0f)};
                f.dlc = 8u;
                (void)epac_can_set_velocity_pack(f.data, &m, sizeof(f.data));
            }
            if ((f.id & 0x1Fu) == EPAC_CMD_COMMAND && (fuzz_next() % 4u) == 0u) {
                f.dlc = 1u;   /* a share of real commands, mostly Enable */
                f.data[0] = (uint8_t)((fuzz_next() % 8u == 0u) ? 1u + fuzz_next() % 4u : 1u);
            }
            inject(&f);
        }
        fake_hal.velocity_m_per_s = v;
        tick();
        const float u = fake_hal.last_cmd_n;
        TEST_ASSERT_TRUE(fabsf(u) <= fmax);
        TEST_ASSERT_TRUE(fabsf(drive.app.sp.cmd_vd_m_per_s) <= vmax);
        if (drive.state == EPAC_STATE_OPERATION_ENABLED) {
            enabled_ticks++;
        }
        /* the plant over the next 1 ms: m dv/dt = u - f_c sgn(v) */
        const float fr = (v > 0.0f) ? 50.0f : ((v < 0.0f) ? -50.0f : 0.0f);
        float dv = 1e-3f * (u - fr) / 10.0f;
        if (v != 0.0f && fabsf(dv) > fabsf(v) && (dv > 0.0f) != (v > 0.0f) && fabsf(u) < 50.0f) {
            dv = -v;   /* friction stops the body, it does not reverse it */
        }
        v += dv;
        v_peak = fmaxf(v_peak, fabsf(v));
        u_peak = fmaxf(u_peak, fabsf(u));
    }
    printf("  random traffic: enabled %u of 30000 ticks, |u| <= %.1f N, |v| <= %.3f m/s, "
           "watchdog trips %u, overspeed %u\n", enabled_ticks, (double)u_peak, (double)v_peak,
           drive.counters.watchdog_trips, drive.app.counters.overspeed);
    TEST_ASSERT_TRUE(enabled_ticks > 1000u);   /* the traffic did drive it */
    TEST_ASSERT_TRUE(u_peak > 100.0f);
    TEST_ASSERT_TRUE(v_peak <= EPAC_OVERSPEED_FACTOR * vmax + 0.1f);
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
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, drive.state);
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
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_ACTUATOR, drive.fault);
    TEST_ASSERT_FALSE(fake_hal.motor_enabled);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_cmd_n);
    /* the Enable frame was carried out, not refused */
    TEST_ASSERT_EQUAL_UINT32(0u, drive.proto.counters.rx_rejected);
    TEST_ASSERT_EQUAL_UINT8(EPAC_FAULT_ACTUATOR, last_heartbeat().fault_code);
    /* the direct API says so */
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_ACTUATOR, epac_drive_command(&drive, EPAC_DRIVE_CMD_ENABLE));
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, drive.state);
    TEST_ASSERT_FALSE(fake_hal.motor_enabled);
    tick();
    fake_hal.motor_enable_status = EPAC_OK;
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    tick();
    enable_and_run();
    TEST_ASSERT_TRUE(fake_hal.motor_enabled);
}

/* ---- the port's status ----------------------------------------------------------- */

static uint32_t heartbeats_until_next(void)
{
    const uint32_t hb0 = count_tx(EPAC_CMD_HEARTBEAT);
    uint32_t n = 0u;
    while (count_tx(EPAC_CMD_HEARTBEAT) == hb0 && n < 1000u) {
        tick();
        n++;
    }
    TEST_ASSERT_TRUE(n < 1000u);
    return n;
}

static struct epac_can_port_status_t last_port_status(void)
{
    struct epac_can_port_status_t ps;
    const epac_can_frame_t *f = last_tx(EPAC_CMD_PORT_STATUS);
    TEST_ASSERT_NOT_NULL(f);
    TEST_ASSERT_EQUAL_UINT8(EPAC_CAN_PORT_STATUS_LENGTH, f->dlc);
    TEST_ASSERT_EQUAL_INT(0, epac_can_port_status_unpack(&ps, f->data, f->dlc));
    return ps;
}

void test_port_status_follows_a_heartbeat_when_it_changed(void)
{
    ticks(350);   /* nominal: heartbeats, no PortStatus */
    TEST_ASSERT_TRUE(count_tx(EPAC_CMD_HEARTBEAT) >= 4u);
    TEST_ASSERT_EQUAL_UINT32(0u, count_tx(EPAC_CMD_PORT_STATUS));
    TEST_ASSERT_TRUE(fake_hal.port_polls >= 4u);   /* polled at each heartbeat */
    fake_hal.port.can_tec = 17u;
    fake_hal.port.can_rec = 3u;
    fake_hal.port.can_rx_overflow = 70000u;          /* saturates on the bus */
    fake_hal.port.can_bus_off_count = 2u;
    (void)heartbeats_until_next();
    TEST_ASSERT_EQUAL_UINT32(1u, count_tx(EPAC_CMD_PORT_STATUS));
    /* it comes right after its heartbeat (telemetry, low priority, follows) */
    uint32_t at = fake_hal.can_tx_count - 1u;
    while (fake_hal.can_tx[at % FAKE_HAL_CAN_TX_MAX].id != EPAC_CAN_ID(NODE, EPAC_CMD_HEARTBEAT)) {
        at--;
    }
    TEST_ASSERT_EQUAL_HEX32(EPAC_CAN_ID(NODE, EPAC_CMD_PORT_STATUS),
                            fake_hal.can_tx[(at + 1u) % FAKE_HAL_CAN_TX_MAX].id);
    struct epac_can_port_status_t ps = last_port_status();
    TEST_ASSERT_EQUAL_UINT8(17u, ps.can_tec);
    TEST_ASSERT_EQUAL_UINT8(3u, ps.can_rec);
    TEST_ASSERT_EQUAL_UINT16(65535u, ps.rx_overflow_count);
    TEST_ASSERT_EQUAL_UINT8(2u, ps.bus_off_count);
    TEST_ASSERT_EQUAL_UINT8(0u, ps.flag_bus_off);
    TEST_ASSERT_EQUAL_UINT8(EPAC_CLOCK_CRYSTAL, ps.clock_source);
    /* unchanged: none with the next heartbeats */
    (void)heartbeats_until_next();
    (void)heartbeats_until_next();
    TEST_ASSERT_EQUAL_UINT32(1u, count_tx(EPAC_CMD_PORT_STATUS));
    fake_hal.port.tick_overruns = 70000u;
    fake_hal.port.can_bus_off = true;
    fake_hal.port.can_error_passive = true;
    fake_hal.port.clock = EPAC_CLOCK_INTERNAL_PLL;
    (void)heartbeats_until_next();
    ps = last_port_status();
    TEST_ASSERT_EQUAL_UINT32(2u, count_tx(EPAC_CMD_PORT_STATUS));
    TEST_ASSERT_EQUAL_UINT16(65535u, ps.tick_overrun_count);
    TEST_ASSERT_EQUAL_UINT8(1u, ps.flag_bus_off);
    TEST_ASSERT_EQUAL_UINT8(1u, ps.flag_error_passive);
    TEST_ASSERT_EQUAL_UINT8(EPAC_CLOCK_INTERNAL_PLL, ps.clock_source);
    epac_drive_status_t st;
    epac_drive_status(&drive, &st);
    TEST_ASSERT_EQUAL_UINT32(70000u, st.port.tick_overruns);
    TEST_ASSERT_EQUAL_UINT32(2u, st.drive.port_reports);
}

void test_port_alarm_flag(void)
{
    ticks(5);
    TEST_ASSERT_EQUAL_UINT8(0u, last_heartbeat().flag_port_alarm);
    fake_hal.port.can_tec = 100u;   /* a count alone is no alarm */
    (void)heartbeats_until_next();
    TEST_ASSERT_EQUAL_UINT8(0u, last_heartbeat().flag_port_alarm);
    fake_hal.port.tick_overruns = 1u;   /* something lost: once */
    (void)heartbeats_until_next();
    TEST_ASSERT_EQUAL_UINT8(1u, last_heartbeat().flag_port_alarm);
    (void)heartbeats_until_next();
    TEST_ASSERT_EQUAL_UINT8(0u, last_heartbeat().flag_port_alarm);
    fake_hal.port.can_rx_overflow = 1u;
    (void)heartbeats_until_next();
    TEST_ASSERT_EQUAL_UINT8(1u, last_heartbeat().flag_port_alarm);
    fake_hal.port.can_bus_off_count = 1u;
    (void)heartbeats_until_next();
    TEST_ASSERT_EQUAL_UINT8(1u, last_heartbeat().flag_port_alarm);
    fake_hal.port.can_error_passive = true;   /* a condition: while it lasts */
    (void)heartbeats_until_next();
    (void)heartbeats_until_next();
    TEST_ASSERT_EQUAL_UINT8(1u, last_heartbeat().flag_port_alarm);
    fake_hal.port.can_error_passive = false;
    fake_hal.port.clock = EPAC_CLOCK_INTERNAL;
    (void)heartbeats_until_next();
    (void)heartbeats_until_next();
    TEST_ASSERT_EQUAL_UINT8(1u, last_heartbeat().flag_port_alarm);
    fake_hal.port.clock = EPAC_CLOCK_CRYSTAL;
    fake_hal.port.can_bus_off = true;
    (void)heartbeats_until_next();
    TEST_ASSERT_EQUAL_UINT8(1u, last_heartbeat().flag_port_alarm);
    fake_hal.port.can_bus_off = false;
    (void)heartbeats_until_next();
    (void)heartbeats_until_next();
    TEST_ASSERT_EQUAL_UINT8(0u, last_heartbeat().flag_port_alarm);
}

void test_port_status_query(void)
{
    tick();
    const epac_can_frame_t q = mk(NODE, EPAC_CMD_PORT_STATUS_QUERY, 0u);
    inject(&q);
    tick();
    TEST_ASSERT_EQUAL_UINT32(1u, count_tx(EPAC_CMD_PORT_STATUS));   /* nominal, on request */
    TEST_ASSERT_EQUAL_UINT8(0u, last_port_status().can_tec);
    fake_hal.port.can_rec = 9u;
    inject(&q);
    tick();
    TEST_ASSERT_EQUAL_UINT8(9u, last_port_status().can_rec);
    const epac_can_frame_t bad = mk(NODE, EPAC_CMD_PORT_STATUS_QUERY, 1u);
    inject(&bad);
    tick();
    TEST_ASSERT_EQUAL_UINT32(2u, count_tx(EPAC_CMD_PORT_STATUS));
    TEST_ASSERT_EQUAL_UINT32(1u, drive.proto.counters.rej_dlc);
}

/* ---- the parameter store ----------------------------------------------------------- */

static void send_store_op(unsigned cmd)
{
    const epac_can_frame_t f = mk(NODE, cmd, 0u);
    inject(&f);
}

static struct epac_can_param_store_response_t last_store_response(void)
{
    struct epac_can_param_store_response_t r;
    const epac_can_frame_t *f = last_tx(EPAC_CMD_PARAM_STORE_RESPONSE);
    TEST_ASSERT_NOT_NULL(f);
    TEST_ASSERT_EQUAL_INT(0, epac_can_param_store_response_unpack(&r, f->data, f->dlc));
    return r;
}

static float param_value(epac_param_id_t id)
{
    float v = NAN;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_read(&drive, id, &v));
    return v;
}

/* A fresh drive on the same fake (a reboot: the store stays). */
static void reboot(void)
{
    const bool present = fake_hal.store_present;
    uint8_t keep[FAKE_HAL_STORE_MAX];
    const size_t len = fake_hal.store_len;
    memcpy(keep, fake_hal.store, len);
    fake_hal_reset();
    fake_hal.store_present = present;
    memcpy(fake_hal.store, keep, len);
    fake_hal.store_len = len;
    drive_check_init(&check);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_init(&drive, &cfg, &dcfg, NULL));
}

/* A record of the given entries in the fake's store. */
static void store_record(const epac_pstore_entry_t *e, size_t n)
{
    fake_hal.store_present = true;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(fake_hal.store, sizeof(fake_hal.store), 7u,
                                                      e, n, &fake_hal.store_len));
}

void test_param_save_and_load_round_trip(void)
{
    fake_hal.store_present = true;
    send_param_write(EPAC_PARAM_K, 50.0f);
    send_param_write(EPAC_PARAM_WATCHDOG_MS, 250.0f);
    send_store_op(EPAC_CMD_PARAM_SAVE);
    tick();
    struct epac_can_param_store_response_t r = last_store_response();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_OP_SAVE, r.op);
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_OK, r.status);
    TEST_ASSERT_EQUAL_UINT8(41u, r.count);   /* every parameter but dt and node_id */
    TEST_ASSERT_EQUAL_UINT32(1u, r.seq);
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.store_writes);
    /* the record itself: CRC-checked, k = 50, no read-only parameter */
    uint32_t seq = 0u;
    epac_pstore_entry_t e[EPAC_PSTORE_MAX_ENTRIES];
    size_t n = 0u;
    size_t used = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_decode(fake_hal.store, fake_hal.store_len, &seq, e,
                                                      EPAC_PSTORE_MAX_ENTRIES, &n, &used));
    TEST_ASSERT_EQUAL_UINT32(41u, (uint32_t)n);
    bool k_found = false;
    for (size_t i = 0; i < n; i++) {
        TEST_ASSERT_TRUE(e[i].id != EPAC_PARAM_DT && e[i].id != EPAC_PARAM_NODE_ID);
        if (e[i].id == EPAC_PARAM_K) {
            k_found = e[i].value == 50.0f;
        }
    }
    TEST_ASSERT_TRUE(k_found);
    /* ParamLoad puts the stored values back */
    send_param_write(EPAC_PARAM_K, 20.0f);
    tick();
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 20.0f, param_value(EPAC_PARAM_K));
    send_store_op(EPAC_CMD_PARAM_LOAD);
    tick();
    r = last_store_response();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_OP_LOAD, r.op);
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_OK, r.status);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 50.0f, param_value(EPAC_PARAM_K));
    /* a second save counts the sequence on */
    send_store_op(EPAC_CMD_PARAM_SAVE);
    tick();
    TEST_ASSERT_EQUAL_UINT32(2u, last_store_response().seq);
    /* at the next start the stored settings replace the defaults */
    reboot();
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 50.0f, param_value(EPAC_PARAM_K));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 250.0f, param_value(EPAC_PARAM_WATCHDOG_MS));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, (float)NODE, param_value(EPAC_PARAM_NODE_ID));   /* the port's */
    tick();
    r = last_store_response();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_OP_BOOT, r.op);
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_OK, r.status);
    TEST_ASSERT_EQUAL_UINT32(2u, r.seq);
    epac_drive_status_t st;
    epac_drive_status(&drive, &st);
    TEST_ASSERT_EQUAL_INT(EPAC_STORE_OK, st.store_boot.result);
    TEST_ASSERT_FALSE(st.store_bad);
    TEST_ASSERT_EQUAL_UINT32(1u, st.drive.param_loads);
    TEST_ASSERT_EQUAL_UINT8(0u, last_heartbeat().flag_param_store_bad);
    /* and it drives with them */
    enable_and_run();
}

void test_param_store_never_written_while_enabled(void)
{
    fake_hal.store_present = true;
    enable_and_run();
    send_setvel(1.0f, 0.0f);
    send_store_op(EPAC_CMD_PARAM_SAVE);
    tick();
    struct epac_can_param_store_response_t r = last_store_response();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_REFUSED_IN_STATE, r.status);
    TEST_ASSERT_EQUAL_UINT32(0u, fake_hal.store_writes);
    TEST_ASSERT_EQUAL_UINT32(1u, drive.proto.counters.rej_state);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
    send_setvel(1.0f, 0.0f);
    send_store_op(EPAC_CMD_PARAM_LOAD);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_REFUSED_IN_STATE, last_store_response().status);
    (void)heartbeats_until_next();
    TEST_ASSERT_EQUAL_UINT8(1u, last_heartbeat().flag_param_refused);
    /* in Fault too (only SwitchOnDisabled writes) */
    ticks(150);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE, epac_drive_param_save(&drive, NULL));
    TEST_ASSERT_EQUAL_UINT32(0u, fake_hal.store_writes);
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    send_store_op(EPAC_CMD_PARAM_SAVE);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_OK, last_store_response().status);
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.store_writes);
    /* a DLC other than 0 is a bad frame */
    const epac_can_frame_t bad = mk(NODE, EPAC_CMD_PARAM_SAVE, 1u);
    inject(&bad);
    tick();
    TEST_ASSERT_EQUAL_UINT32(1u, drive.proto.counters.rej_dlc);
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.store_writes);
}

void test_boot_with_a_corrupt_record_keeps_the_defaults_and_says_so(void)
{
    const epac_pstore_entry_t e[1] = {{EPAC_PARAM_K, 50.0f}};
    store_record(e, 1u);
    fake_hal.store[12] ^= 0x01u;   /* one bit of the stored record */
    reboot();
    TEST_ASSERT_FLOAT_WITHIN(0.0f, cfg.gains.k_per_s, param_value(EPAC_PARAM_K));
    epac_drive_status_t st;
    epac_drive_status(&drive, &st);
    TEST_ASSERT_EQUAL_INT(EPAC_STORE_CORRUPT, st.store_boot.result);
    TEST_ASSERT_TRUE(st.store_bad);
    tick();
    struct epac_can_param_store_response_t r = last_store_response();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_OP_BOOT, r.op);
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_CORRUPT, r.status);
    TEST_ASSERT_EQUAL_UINT8(1u, last_heartbeat().flag_param_store_bad);
    TEST_ASSERT_EQUAL_UINT8(1u, last_heartbeat().flag_param_refused);
    /* ParamLoad finds it damaged too; the settings in force stay */
    send_param_write(EPAC_PARAM_K, 30.0f);
    send_store_op(EPAC_CMD_PARAM_LOAD);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_CORRUPT, last_store_response().status);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 30.0f, param_value(EPAC_PARAM_K));
    /* a save repairs the store and clears the flag */
    send_store_op(EPAC_CMD_PARAM_SAVE);
    ticks(101);
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_OK, last_store_response().status);
    TEST_ASSERT_EQUAL_UINT8(0u, last_heartbeat().flag_param_store_bad);
    reboot();
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 30.0f, param_value(EPAC_PARAM_K));
    /* the drive still runs on the defaults after a bad boot */
    enable_and_run();
}

void test_boot_record_is_all_or_nothing(void)
{
    static const struct {
        const char *what;
        epac_pstore_entry_t e[2];
        epac_param_id_t bad;
    } cases[] = {
        {"unstable l2 (validation)", {{EPAC_PARAM_K, 50.0f}, {EPAC_PARAM_L2, 2.0f}}, EPAC_PARAM_L2},
        {"k out of range", {{EPAC_PARAM_FC, 40.0f}, {EPAC_PARAM_K, -1.0f}}, EPAC_PARAM_K},
        {"read-only dt", {{EPAC_PARAM_K, 50.0f}, {EPAC_PARAM_DT, 0.002f}}, EPAC_PARAM_DT},
        {"read-only node_id", {{EPAC_PARAM_K, 50.0f}, {EPAC_PARAM_NODE_ID, 9.0f}}, EPAC_PARAM_NODE_ID},
        {"unknown id 99", {{EPAC_PARAM_K, 50.0f}, {99u, 1.0f}}, (epac_param_id_t)99},
        {"k twice", {{EPAC_PARAM_K, 50.0f}, {EPAC_PARAM_K, 60.0f}}, EPAC_PARAM_K},
        {"fs below fc (order)", {{EPAC_PARAM_K, 50.0f}, {EPAC_PARAM_FS, 1.0f}}, EPAC_PARAM_FS},
        {"mode not whole", {{EPAC_PARAM_K, 50.0f}, {EPAC_PARAM_MODE, 0.5f}}, EPAC_PARAM_MODE},
    };
    for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        store_record(cases[i].e, 2u);
        reboot();
        epac_drive_status_t st;
        epac_drive_status(&drive, &st);
        TEST_ASSERT_EQUAL_INT_MESSAGE(EPAC_STORE_INVALID, st.store_boot.result, cases[i].what);
        TEST_ASSERT_EQUAL_INT_MESSAGE(cases[i].bad, st.store_boot.bad_param, cases[i].what);
        TEST_ASSERT_TRUE_MESSAGE(st.store_bad, cases[i].what);
        /* nothing of it applied, not even the good entry */
        TEST_ASSERT_FLOAT_WITHIN_MESSAGE(0.0f, cfg.gains.k_per_s, param_value(EPAC_PARAM_K), cases[i].what);
        TEST_ASSERT_FLOAT_WITHIN_MESSAGE(0.0f, cfg.model.fc_n, param_value(EPAC_PARAM_FC), cases[i].what);
        TEST_ASSERT_FLOAT_WITHIN_MESSAGE(0.0f, (float)NODE, param_value(EPAC_PARAM_NODE_ID), cases[i].what);
        tick();
        const struct epac_can_param_store_response_t r = last_store_response();
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(EPAC_STORE_INVALID, r.status, cases[i].what);
        TEST_ASSERT_EQUAL_UINT32_MESSAGE((uint8_t)cases[i].bad, r.bad_param_id, cases[i].what);
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(2u, r.count, cases[i].what);
    }
}

void test_store_absent_empty_and_failing(void)
{
    /* no store (setUp's drive): no boot report; ParamSave/Load say so */
    tick();
    TEST_ASSERT_EQUAL_UINT32(0u, count_tx(EPAC_CMD_PARAM_STORE_RESPONSE));
    send_store_op(EPAC_CMD_PARAM_SAVE);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_NO_STORE, last_store_response().status);
    TEST_ASSERT_EQUAL_UINT32(0u, drive.proto.counters.rx_rejected);   /* answered, not refused */
    /* an empty store: reported at boot, nothing changes, no flag */
    fake_hal.store_present = true;
    fake_hal.store_len = 0u;
    reboot();
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_EMPTY, last_store_response().status);
    TEST_ASSERT_EQUAL_UINT8(0u, last_heartbeat().flag_param_store_bad);
    send_param_write(EPAC_PARAM_K, 30.0f);
    send_store_op(EPAC_CMD_PARAM_LOAD);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_EMPTY, last_store_response().status);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 30.0f, param_value(EPAC_PARAM_K));
    /* the port fails to write: IoError, nothing counted as saved */
    fake_hal.store_write_status = EPAC_ERR_INPUT;
    send_store_op(EPAC_CMD_PARAM_SAVE);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_IO_ERROR, last_store_response().status);
    epac_drive_status_t st;
    epac_drive_status(&drive, &st);
    TEST_ASSERT_EQUAL_UINT32(0u, st.drive.param_saves);
    /* ... or to read at boot: IoError, the defaults, the flag */
    fake_hal.store_write_status = EPAC_OK;
    const epac_pstore_entry_t e[1] = {{EPAC_PARAM_K, 50.0f}};
    store_record(e, 1u);
    reboot();
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 50.0f, param_value(EPAC_PARAM_K));
    fake_hal.store_read_status = EPAC_ERR_INPUT;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_init(&drive, &cfg, &dcfg, NULL));
    epac_drive_status(&drive, &st);
    TEST_ASSERT_EQUAL_INT(EPAC_STORE_IO_ERROR, st.store_boot.result);
    TEST_ASSERT_TRUE(st.store_bad);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, cfg.gains.k_per_s, param_value(EPAC_PARAM_K));
    /* a store that holds no record where the port says there is one */
    fake_hal.store_read_status = EPAC_OK;
    memset(fake_hal.store, 0xFF, 64u);
    fake_hal.store_len = 64u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_init(&drive, &cfg, &dcfg, NULL));
    epac_drive_status(&drive, &st);
    TEST_ASSERT_EQUAL_INT(EPAC_STORE_CORRUPT, st.store_boot.result);
    TEST_ASSERT_TRUE(st.store_bad);
}

#define DRIVE_C "firmware/src/epac_drive.c"

/* Programmer bugs trip EPAC_ASSERT: a NULL drive, config or result pointer. */
void test_programmer_bugs_assert(void)
{
    float v = 0.0f;
    epac_settings_t st;
    epac_drive_status_t snap;
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_init(NULL, &cfg, &dcfg, NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_init(&drive, NULL, &dcfg, NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_init(&drive, &cfg, NULL, NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_command(NULL, EPAC_DRIVE_CMD_ENABLE));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_set_velocity(NULL, 0.0f, 0.0f));
    EXPECT_EPAC_ASSERT(DRIVE_C, epac_drive_settings(NULL, &st));
    EXPECT_EPAC_ASSERT(DRIVE_C, epac_drive_settings(&drive, NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_param_read(NULL, EPAC_PARAM_K, &v));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_param_read(&drive, EPAC_PARAM_K, NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_param_write(NULL, EPAC_PARAM_K, 1.0f, NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, epac_drive_status(NULL, &snap));
    EXPECT_EPAC_ASSERT(DRIVE_C, epac_drive_status(&drive, NULL));
    EXPECT_EPAC_ASSERT(DRIVE_C, (void)epac_drive_tick(NULL));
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

/* Re-init the drive with dc (after changing a setting of the test's dcfg). */
static void reinit(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_init(&drive, &cfg, &dcfg, NULL));
    drive_check_init(&check);
}

/* What each command returns in each state (direct API): a repeated Enable
 * or Disable and a ClearFault with nothing to clear are fine, a ClearFault
 * while enabled is refused and leaves the drive enabled. */
void test_command_results_in_every_state(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&drive, EPAC_DRIVE_CMD_DISABLE));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&drive, EPAC_DRIVE_CMD_CLEAR_FAULT));
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&drive, EPAC_DRIVE_CMD_ENABLE));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&drive, EPAC_DRIVE_CMD_ENABLE));
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE, epac_drive_command(&drive, EPAC_DRIVE_CMD_CLEAR_FAULT));
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&drive, EPAC_DRIVE_CMD_EMERGENCY_STOP));
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_QUICK_STOP_ACTIVE, drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE, epac_drive_command(&drive, EPAC_DRIVE_CMD_ENABLE));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE, epac_drive_command(&drive, EPAC_DRIVE_CMD_DISABLE));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&drive, EPAC_DRIVE_CMD_CLEAR_FAULT));
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, drive.state);
    /* over the bus the same commands are accepted frames */
    const uint32_t accepted = drive.proto.counters.rx_accepted;
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_EMERGENCY_STOP_CHOICE);
    tick();
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    tick();
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_UINT32(accepted + 3u, drive.proto.counters.rx_accepted);
    TEST_ASSERT_EQUAL_UINT32(0u, drive.proto.counters.rx_rejected);
}

/* After an Enable it takes exactly EPAC_SENSOR_FAULT_TICKS failed reads in
 * a row to fault: one fewer does not. */
void test_enable_restarts_the_sensor_fault_count(void)
{
    dcfg.watchdog_ms = 0u;
    reinit();
    for (int round = 0; round < 2; round++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&drive, EPAC_DRIVE_CMD_ENABLE));
        fake_hal.encoder_status = EPAC_ERR_SENSOR;
        for (uint32_t n = 0; n + 1u < EPAC_SENSOR_FAULT_TICKS; n++) {
            tick();
            TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
        }
        if (round == 0) {   /* stop short, disable, and start again */
            TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&drive, EPAC_DRIVE_CMD_DISABLE));
            fake_hal.encoder_status = EPAC_OK;
            tick();
            continue;
        }
        tick();
        TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, drive.state);
        TEST_ASSERT_EQUAL_INT(EPAC_FAULT_SENSOR, drive.fault);
    }
}

/* Four failed reads, then a read that works but a force the driver refuses:
 * the fault is the actuator's, not the sensor's. */
void test_actuator_refusal_after_sensor_errors_is_an_actuator_fault(void)
{
    dcfg.watchdog_ms = 0u;
    reinit();
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&drive, EPAC_DRIVE_CMD_ENABLE));
    fake_hal.encoder_status = EPAC_ERR_SENSOR;
    ticks((int)EPAC_SENSOR_FAULT_TICKS - 1);
    fake_hal.encoder_status = EPAC_OK;
    fake_hal.motor_status = EPAC_ERR_ACTUATOR;
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_ACTUATOR, drive.fault);
}

/* A compensator whose estimate blows up (its observer state made
 * non-finite: the paper's observer, or the robust mode's predictor) faults
 * the drive as Diverged, with 0 N in that tick. */
void test_divergence_faults_the_drive(void)
{
    fake_hal.velocity_m_per_s = 0.4f;
    enable_and_run();
    if (drive.app.comp.mode == EPAC_MODE_ROBUST) {
        drive.app.comp.robust.vhat_m_per_s = INFINITY;
    } else {
        drive.app.comp.observer.vhat_m_per_s = INFINITY;
    }
    send_setvel(1.0f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_DIVERGED, drive.fault);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_cmd_n);
}

/* The snapshot carries the counters and flags as the drive has them. */
void test_snapshot_counters_and_flags(void)
{
    cfg.force_max_n = 5.0f;   /* saturates at once */
    reinit();
    fake_hal.velocity_m_per_s = 0.4f;
    enable_and_run();
    fake_hal.can_tx_budget = 0;   /* nothing leaves: the queue overflows */
    for (int n = 0; n < 60; n++) {
        send_setvel(1.0f, 0.0f);
        tick();
    }
    epac_drive_status_t st;
    memset(&st, 0, sizeof(st));
    epac_drive_status(&drive, &st);
    TEST_ASSERT_EQUAL_UINT32(61u, st.tick_count);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, st.state);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 5.0f, drive.app.comp.force_max_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 5.0f, fabsf(st.u_n));
    TEST_ASSERT_TRUE(st.saturated);
    TEST_ASSERT_TRUE(drive.txq.overflow > 0u);
    TEST_ASSERT_EQUAL_UINT32(drive.txq.overflow, st.tx_overflow);
    TEST_ASSERT_EQUAL_UINT32(61u, st.app.ticks);
    TEST_ASSERT_EQUAL_UINT32(drive.app.counters.sensor_faults, st.app.sensor_faults);
    TEST_ASSERT_EQUAL_UINT32(1u, st.drive.heartbeats);   /* the first tick's */
    fake_hal.can_tx_budget = -1;
    ticks(250);
    TEST_ASSERT_EQUAL_UINT32(drive.counters.heartbeats, count_tx(EPAC_CMD_HEARTBEAT));
    TEST_ASSERT_EQUAL_UINT32(4u, count_tx(EPAC_CMD_HEARTBEAT));   /* 0 ... 300 ms */
}

/* At most EPAC_RX_MAX_PER_TICK frames are taken per tick; the rest wait. */
void test_rx_frames_per_tick_bounded(void)
{
    for (uint32_t n = 0; n < EPAC_RX_MAX_PER_TICK + 8u; n++) {
        epac_can_frame_t f = mk(NODE, EPAC_CMD_VERSION_QUERY, 0u);
        inject(&f);
    }
    tick();
    TEST_ASSERT_EQUAL_UINT32(EPAC_RX_MAX_PER_TICK, drive.proto.counters.rx_frames);
    tick();
    TEST_ASSERT_EQUAL_UINT32(EPAC_RX_MAX_PER_TICK + 8u, drive.proto.counters.rx_frames);
}

/* A port whose timer ticks every 1.5 ms: elapsed times jump past the exact
 * 100 ms, and the watchdog and the heartbeat still come at the first tick at
 * or after it. */
void test_uneven_ticks_watchdog_and_heartbeat(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&drive, EPAC_DRIVE_CMD_ENABLE));
    uint32_t hb = 0u;
    for (int n = 0; n < 200; n++) {   /* 300 ms */
        (void)epac_drive_tick(&drive);
        if (drive.counters.heartbeats != hb) {
            hb = drive.counters.heartbeats;
        }
        if (fake_hal.clock_us < 100000u) {
            TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
        }
        fake_hal.clock_us += 1500u;
    }
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_WATCHDOG, drive.fault);
    TEST_ASSERT_EQUAL_UINT32(3u, hb);   /* at 0, 100.5 and 201 ms (300 ms is past the end) */
}

/* watchdog_ms = 1, the smallest on: it trips 1 ms after the last
 * set-point; and it counts only while enabled. */
void test_watchdog_of_1_ms_and_only_while_enabled(void)
{
    dcfg.watchdog_ms = 1u;
    reinit();
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&drive, EPAC_DRIVE_CMD_ENABLE));
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_WATCHDOG, drive.fault);
    TEST_ASSERT_EQUAL_UINT32(1u, drive.counters.watchdog_trips);
    ticks(50);   /* faulted: nothing more to trip */
    TEST_ASSERT_EQUAL_UINT32(1u, drive.counters.watchdog_trips);
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_EMERGENCY_STOP_CHOICE);
    ticks(50);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_QUICK_STOP_ACTIVE, drive.state);
    TEST_ASSERT_EQUAL_UINT32(1u, drive.counters.watchdog_trips);
}

/* Telemetry samples on the first tick and every decimation after it (100 Hz
 * at 1 kHz: ticks 1, 11, 21, ...); off means none at all; 0.05 Hz means one
 * every 20 000 ticks. */
void test_telemetry_phase_off_and_slow(void)
{
    tick();
    TEST_ASSERT_EQUAL_UINT32(1u, count_tx(EPAC_CMD_TELEMETRY_A));
    ticks(9);
    TEST_ASSERT_EQUAL_UINT32(1u, count_tx(EPAC_CMD_TELEMETRY_A));
    tick();
    TEST_ASSERT_EQUAL_UINT32(2u, count_tx(EPAC_CMD_TELEMETRY_A));
    fake_hal_reset();
    dcfg.telemetry_hz = 0.0f;
    reinit();
    ticks(300);
    TEST_ASSERT_EQUAL_UINT32(0u, count_tx(EPAC_CMD_TELEMETRY_A));
    TEST_ASSERT_EQUAL_UINT32(0u, drive.counters.telemetry_samples);
    fake_hal_reset();
    dcfg.telemetry_hz = 0.05f;
    reinit();
    ticks(20000);
    TEST_ASSERT_EQUAL_UINT32(1u, count_tx(EPAC_CMD_TELEMETRY_A));
    tick();
    TEST_ASSERT_EQUAL_UINT32(2u, count_tx(EPAC_CMD_TELEMETRY_A));
}

/* The heartbeat's Saturated and AdaptFrozen flags say whether the force was
 * clipped / α̂ held since the previous heartbeat; after an EmergencyStop
 * there is no force, so no longer saturated. */
void test_heartbeat_flags_follow_saturation_and_freezing(void)
{
    cfg.force_max_n = 150.0f;
    reinit();
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&drive, EPAC_DRIVE_CMD_ENABLE));
    float v = 0.0f;
    uint32_t sat0 = 0u;
    uint32_t frz0 = 0u;
    uint32_t hb = drive.counters.heartbeats;
    int seen_sat = 0;
    int seen_frz = 0;
    int seen_quiet = 0;
    for (int n = 0; n < 4000; n++) {
        const float t = (float)n * 1e-3f;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_set_velocity(&drive, 2.0f * sinf(5.0f * t),
                                                               10.0f * cosf(5.0f * t)));
        fake_hal.velocity_m_per_s = v;
        tick();
        const float f = 100.0f * ((v > 0.0f) ? 1.0f : ((v < 0.0f) ? -1.0f : 0.0f));
        v += 1e-3f * (fake_hal.last_cmd_n - f) / cfg.model.mass_kg;
        if (drive.counters.heartbeats != hb) {
            hb = drive.counters.heartbeats;
            const struct epac_can_heartbeat_t h = last_heartbeat();
            const uint32_t sat = drive.app.comp.counters.saturations;
            const uint32_t frz = drive.app.comp.adapt.frozen_count;
            TEST_ASSERT_EQUAL_UINT8(sat != sat0 ? 1u : 0u, h.flag_saturated);
            TEST_ASSERT_EQUAL_UINT8(frz != frz0 ? 1u : 0u, h.flag_adapt_frozen);
            seen_sat += (sat != sat0);
            seen_frz += (frz != frz0);
            seen_quiet += (sat == sat0);
            sat0 = sat;
            frz0 = frz;
        }
    }
    TEST_ASSERT_GREATER_THAN_INT(0, seen_sat);
    TEST_ASSERT_GREATER_THAN_INT(0, seen_frz);
    TEST_ASSERT_GREATER_THAN_INT(0, seen_quiet);
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_EMERGENCY_STOP_CHOICE);
    ticks(250);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_QUICK_STOP_ACTIVE, drive.state);
    TEST_ASSERT_EQUAL_UINT8(0u, last_heartbeat().flag_saturated);
    TEST_ASSERT_EQUAL_UINT8(0u, last_heartbeat().flag_adapt_frozen);
}

/* Writing a drive setting (heartbeat_ms) does not rebuild the application:
 * its counters keep counting. */
void test_drive_setting_write_keeps_the_application(void)
{
    ticks(10);
    TEST_ASSERT_EQUAL_UINT32(10u, drive.app.counters.ticks);
    TEST_ASSERT_EQUAL_INT(EPAC_OK,
                          epac_drive_param_write(&drive, EPAC_PARAM_HEARTBEAT_MS, 200.0f, NULL));
    TEST_ASSERT_EQUAL_UINT32(10u, drive.app.counters.ticks);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_write(&drive, EPAC_PARAM_K, 50.0f, NULL));
    TEST_ASSERT_EQUAL_UINT32(0u, drive.app.counters.ticks);   /* a compensator one does */
}

/* A port whose force limit changed to one the drive cannot use (below the
 * 1e-3 N floor): a compensator write that must rebuild is refused and
 * changes nothing (the value in force reads back, nothing is counted as
 * written, the drive is still disabled and not faulted); a ClearFault,
 * ParamSave and Enable that follow store and run the settings in force. */
void test_write_that_cannot_be_applied_changes_nothing(void)
{
    fake_hal.store_present = true;
    fake_hal.force_limit_n = 1.0e-4f;
    epac_param_id_t bad = EPAC_PARAM_NONE;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_PORT,
                          epac_drive_param_write(&drive, EPAC_PARAM_K, 50.0f, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_FORCE_MAX, bad);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_NONE, drive.fault);
    TEST_ASSERT_EQUAL_UINT32(0u, drive.counters.param_writes);
    float k = 0.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_read(&drive, EPAC_PARAM_K, &k));
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 100.0f, k);
    /* over CAN: OutOfRange, answered with the value in force */
    send_param_write(EPAC_PARAM_K, 50.0f);
    tick();
    const struct epac_can_param_response_t r = last_response();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, r.status);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 100.0f, r.value);
    /* the port's limit back to a usable one: what follows stores and runs
     * the settings that were in force all along */
    fake_hal.force_limit_n = INFINITY;
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_save(&drive, NULL));
    epac_drive_t again;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_init(&again, &cfg, &dcfg, NULL));
    TEST_ASSERT_EQUAL_INT(EPAC_STORE_OK, again.store_boot.result);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 100.0f, again.app.cfg.gains.k_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 500.0f, again.app.cfg.force_max_n);
    fake_hal.velocity_m_per_s = 0.5f;
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    send_setvel(1.0f, 0.0f);
    tick();
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
    TEST_ASSERT_TRUE(fabsf(fake_hal.last_force_n) > 1.0f);
}

/* A port limit the drive cannot use is a configuration error at init,
 * named: the port's, on force_max. */
void test_init_refuses_a_port_limit_it_cannot_use(void)
{
    static const float unusable[] = {1.0e-4f, 2.0e7f, 0.0f, -1.0f, NAN};
    for (size_t i = 0; i < sizeof(unusable) / sizeof(unusable[0]); i++) {
        epac_drive_t d2;
        epac_param_id_t bad = EPAC_PARAM_NONE;
        fake_hal.force_limit_n = unusable[i];
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_PORT, epac_drive_init(&d2, &cfg, &dcfg, &bad));
        TEST_ASSERT_EQUAL_INT(EPAC_PARAM_FORCE_MAX, bad);
    }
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
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
    const uint32_t hb0 = count_tx(EPAC_CMD_HEARTBEAT);
    for (int n = 0; n < 1000; n++) {
        send_setvel(0.5f, 0.0f);
        start_us += TICK_US;
        fake_hal.clock_us = start_us;
        tick();
        TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, drive.state);
    }
    TEST_ASSERT_TRUE(fake_hal.clock_us < 0xFFFF0000u);   /* it wrapped */
    TEST_ASSERT_EQUAL_UINT32(0u, drive.counters.watchdog_trips);
    TEST_ASSERT_EQUAL_UINT32(10u, count_tx(EPAC_CMD_HEARTBEAT) - hb0);
    int n = 0;
    while (drive.state == EPAC_STATE_OPERATION_ENABLED && n < 1000) {
        start_us += TICK_US;
        fake_hal.clock_us = start_us;
        tick();
        n++;
    }
    TEST_ASSERT_EQUAL_INT(100, n);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_WATCHDOG, drive.fault);
    TEST_ASSERT_EQUAL_UINT32(1u, drive.counters.watchdog_trips);
}

/* Parameter answers never push the heartbeat out: 16 and then 32
 * ParamReads (more than the answer level holds) in the ticks a heartbeat
 * is due; every heartbeat goes out in its tick, its Counter counts on
 * without a gap, and the answers that did not fit are counted and flagged. */
void test_heartbeat_never_displaced_by_answers(void)
{
    ticks(100);   /* t = 0 .. 99 ms: the next tick, t = 100 ms, is a heartbeat's */
    const uint32_t hb0 = count_tx(EPAC_CMD_HEARTBEAT);
    uint8_t counter = last_heartbeat().counter;
    for (int round = 0; round < 4; round++) {
        const int reads = (round % 2 == 0) ? 16 : 32;
        for (int i = 0; i < reads; i++) {
            epac_can_frame_t f = mk(NODE, EPAC_CMD_PARAM_READ, 1u);
            f.data[0] = (uint8_t)EPAC_PARAM_K;
            inject(&f);
        }
        tick();
        TEST_ASSERT_EQUAL_UINT32(hb0 + (uint32_t)round + 1u, count_tx(EPAC_CMD_HEARTBEAT));
        const struct epac_can_heartbeat_t hb = last_heartbeat();
        TEST_ASSERT_EQUAL_UINT8((uint8_t)(counter + 1u), hb.counter);
        counter = hb.counter;
        ticks(99);
    }
    TEST_ASSERT_EQUAL_UINT32(2u * (32u - EPAC_TXQ_LEN), drive.txq.overflow);
    TEST_ASSERT_EQUAL_UINT32(2u * 16u + 2u * EPAC_TXQ_LEN, count_tx(EPAC_CMD_PARAM_RESPONSE));
    TEST_ASSERT_EQUAL_UINT8(1u, last_heartbeat().flag_tx_overflow);
}

/* A gain or model parameter of 1e-38 is refused: each has a floor with
 * physical meaning (epac_param_table.c), so an enabled drive never runs
 * with a feedback that commands nothing. */
void test_negligible_gains_refused(void)
{
    static const epac_param_id_t ids[] = {EPAC_PARAM_MASS, EPAC_PARAM_SIGMA0, EPAC_PARAM_SIGMA1,
                                          EPAC_PARAM_SIGMA2, EPAC_PARAM_FC, EPAC_PARAM_VS,
                                          EPAC_PARAM_K, EPAC_PARAM_KO, EPAC_PARAM_GAMMA,
                                          EPAC_PARAM_ROB_LO};
    for (size_t i = 0; i < sizeof(ids) / sizeof(ids[0]); i++) {
        float before = 0.0f;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_read(&drive, ids[i], &before));
        send_param_write((uint8_t)ids[i], 1.0e-38f);
        tick();
        const struct epac_can_param_response_t r = last_response();
        TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, r.status);
        TEST_ASSERT_FLOAT_WITHIN(0.0f, before, r.value);
        const epac_param_info_t *info = epac_param_info(ids[i]);
        TEST_ASSERT_TRUE(info->min > 1.0e-30f);
    }
    TEST_ASSERT_EQUAL_UINT32(0u, drive.counters.param_writes);
}

/* A compensator that was never built (its init failed: magic 0) makes the
 * application's tick answer EPAC_ERR_STATE; an enabled drive treats that as
 * a control it cannot trust and faults (Diverged, 0 N), never runs on at
 * 0 N as if enabled. */
void test_unbuilt_compensator_faults_the_enabled_drive(void)
{
    fake_hal.velocity_m_per_s = 0.5f;
    enable_and_run();
    memset(&drive.app.comp, 0, sizeof(drive.app.comp));   /* as a failed init leaves it */
    send_setvel(0.5f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_DIVERGED, drive.fault);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_cmd_n);
}

/* Telemetry decimation is the nearest whole number of ticks: at 1 kHz,
 * 600 Hz is every 2nd tick (1.67 rounds up), 400 Hz every 3rd (2.5 rounds
 * up), 300 Hz every 3rd (3.33 rounds down). */
void test_telemetry_decimation_rounds_to_nearest(void)
{
    static const struct {
        float hz;
        uint32_t every;
    } cases[] = {{600.0f, 2u}, {400.0f, 3u}, {300.0f, 3u}, {1000.0f, 1u}, {0.05f, 20000u}};
    for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_write(&drive, EPAC_PARAM_TELEMETRY_HZ,
                                                              cases[i].hz, NULL));
        TEST_ASSERT_EQUAL_UINT32(cases[i].every, drive.telemetry_decim);
    }
    TEST_ASSERT_EQUAL_INT(EPAC_OK,
                          epac_drive_param_write(&drive, EPAC_PARAM_TELEMETRY_HZ, 600.0f, NULL));
    const uint32_t before = count_tx(EPAC_CMD_TELEMETRY_A);
    ticks(600);
    TEST_ASSERT_EQUAL_UINT32(300u, count_tx(EPAC_CMD_TELEMETRY_A) - before);
}

/* epac_drive_status writes every field of the list (epac_status_fields.h):
 * over a pattern no field holds after init, no listed member keeps it. */
void test_status_copy_writes_every_listed_field(void)
{
    epac_drive_status_t st;
    memset(&st, 0xA5, sizeof(st));
    epac_drive_status(&drive, &st);
    const uint8_t *raw = (const uint8_t *)&st;
    int checked = 0;
    for (size_t i = 0; i < N_FIELDS; i++) {
        if (FIELDS[i].kind == 'p') {
            continue;
        }
        bool all_pattern = true;
        for (size_t b = 0; b < FIELDS[i].size; b++) {
            all_pattern = all_pattern && raw[FIELDS[i].offset + b] == 0xA5u;
        }
        TEST_ASSERT_FALSE_MESSAGE(all_pattern, FIELDS[i].name);
        checked++;
    }
    TEST_ASSERT_EQUAL_INT(63, checked);   /* every field but the 4 padding bytes */
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_starts_disabled_and_sends_heartbeat);
    RUN_TEST(test_enable_disable_cycle);
    RUN_TEST(test_emergency_stop_latches_until_cleared);
    RUN_TEST(test_broadcast_emergency_stop);
    RUN_TEST(test_watchdog_trips_and_force_is_zero_in_the_same_tick);
    RUN_TEST(test_watchdog_fed_only_by_set_velocity);
    RUN_TEST(test_watchdog_off);
    RUN_TEST(test_bad_frames_rejected_counted_and_safe);
    RUN_TEST(test_other_nodes_and_extended_ids_are_ignored);
    RUN_TEST(test_param_read_and_write_at_tick_boundary);
    RUN_TEST(test_param_write_refusals);
    RUN_TEST(test_drive_param_telemetry_rate);
    RUN_TEST(test_version);
    RUN_TEST(test_heartbeat_every_100_ms_with_counter);
    RUN_TEST(test_telemetry_100_hz_shared_seq);
    RUN_TEST(test_heartbeat_not_starved_by_telemetry);
    RUN_TEST(test_tx_overflow_counted_and_flagged);
    RUN_TEST(test_sensor_faults_fault_the_drive_after_5_periods);
    RUN_TEST(test_actuator_refusal_faults_the_drive);
    RUN_TEST(test_random_frames_never_crash_or_drive_unsafely);
    RUN_TEST(test_regress_param_write_and_enable_in_one_tick);
    RUN_TEST(test_velocity_kind_written_over_can);
    RUN_TEST(test_regress_tiny_telemetry_rate_refused);
    RUN_TEST(test_enable_restarts_the_watchdog);
    RUN_TEST(test_good_read_resets_the_sensor_fault_run);
    RUN_TEST(test_enable_resets_the_sensor_fault_run);
    RUN_TEST(test_overspeed_faults_with_zero_force_in_that_tick);
    RUN_TEST(test_set_velocity_beyond_v_max_refused);
    RUN_TEST(test_status_snapshot_is_what_the_drive_does);
    RUN_TEST(test_direct_api_without_frames);
    RUN_TEST(test_random_traffic_stays_within_the_limits);
    RUN_TEST(test_heartbeat_at_once_on_every_state_change);
    RUN_TEST(test_power_stage_follows_the_state);
    RUN_TEST(test_power_stage_refusing_to_switch_on_faults_the_drive);
    RUN_TEST(test_port_status_follows_a_heartbeat_when_it_changed);
    RUN_TEST(test_port_alarm_flag);
    RUN_TEST(test_port_status_query);
    RUN_TEST(test_param_save_and_load_round_trip);
    RUN_TEST(test_param_store_never_written_while_enabled);
    RUN_TEST(test_boot_with_a_corrupt_record_keeps_the_defaults_and_says_so);
    RUN_TEST(test_boot_record_is_all_or_nothing);
    RUN_TEST(test_store_absent_empty_and_failing);
    RUN_TEST(test_programmer_bugs_assert);
    RUN_TEST(test_state_and_fault_names);
    RUN_TEST(test_command_results_in_every_state);
    RUN_TEST(test_enable_restarts_the_sensor_fault_count);
    RUN_TEST(test_actuator_refusal_after_sensor_errors_is_an_actuator_fault);
    RUN_TEST(test_divergence_faults_the_drive);
    RUN_TEST(test_snapshot_counters_and_flags);
    RUN_TEST(test_rx_frames_per_tick_bounded);
    RUN_TEST(test_uneven_ticks_watchdog_and_heartbeat);
    RUN_TEST(test_watchdog_of_1_ms_and_only_while_enabled);
    RUN_TEST(test_telemetry_phase_off_and_slow);
    RUN_TEST(test_heartbeat_flags_follow_saturation_and_freezing);
    RUN_TEST(test_drive_setting_write_keeps_the_application);
    RUN_TEST(test_write_that_cannot_be_applied_changes_nothing);
    RUN_TEST(test_init_refuses_a_port_limit_it_cannot_use);
    RUN_TEST(test_watchdog_and_heartbeat_with_a_clock_that_runs_during_the_tick);
    RUN_TEST(test_heartbeat_never_displaced_by_answers);
    RUN_TEST(test_negligible_gains_refused);
    RUN_TEST(test_unbuilt_compensator_faults_the_enabled_drive);
    RUN_TEST(test_telemetry_decimation_rounds_to_nearest);
    RUN_TEST(test_status_copy_writes_every_listed_field);
    return UNITY_END();
}
