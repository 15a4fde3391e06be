/*
 * test_drive.c - the CAN drive in simulated time against the fake HAL: the
 * state machine, the watchdog, a table of bad frames (each rejected, counted,
 * flagged, never applied, the drive left safe), parameter access at the tick
 * boundary, version, heartbeat and telemetry timing, and the transmit
 * priorities.  Frames are built with the generated codec (epac_can.h), the
 * same one the firmware uses; test_codec_conformance.py holds that codec
 * against cantools in Python.
 */
#include <math.h>
#include <string.h>
#include "unity.h"
#include "epac/epac_drive.h"
#include "epac_can.h"
#include "fake_hal.h"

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

static epac_config_f32_t cfg;
static epac_drive_config_t dcfg;
static epac_drive_t drive;

void setUp(void)
{
    fake_hal_reset();
    epac_config_default_f32(&cfg);
    cfg.mode = EPAC_DRIVE_TEST_MODE;
    epac_drive_config_default(&dcfg);
    dcfg.node_id = NODE;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_init(&drive, &cfg, &dcfg, NULL));
}

void tearDown(void)
{
}

/* one control period: the clock moves by 1 ms, then the drive ticks */
static void tick(void)
{
    (void)epac_drive_tick(&drive);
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
    fake_hal_can_inject(&f);
}

static void send_setvel(float vd, float vd_dot)
{
    epac_can_frame_t f = mk(NODE, EPAC_CMD_SET_VELOCITY, 8u);
    struct epac_can_set_velocity_t m = {.vd = vd, .vd_dot = vd_dot};
    TEST_ASSERT_EQUAL_INT(8, epac_can_set_velocity_pack(f.data, &m, sizeof(f.data)));
    fake_hal_can_inject(&f);
}

static void send_param_write(uint8_t id, float value)
{
    epac_can_frame_t f = mk(NODE, EPAC_CMD_PARAM_WRITE, 8u);
    struct epac_can_param_write_t m = {.param_id = id, .value = value};
    TEST_ASSERT_EQUAL_INT(8, epac_can_param_write_pack(f.data, &m, sizeof(f.data)));
    fake_hal_can_inject(&f);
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
    TEST_ASSERT_EQUAL_UINT32(2u, drive.counters.rej_state);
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
    TEST_ASSERT_EQUAL_UINT32(100000u, drive.now_us - last_feed_us);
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
        fake_hal_can_inject(&q);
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
    case REJ_DLC:        return drive.counters.rej_dlc;
    case REJ_UNKNOWN:    return drive.counters.rej_unknown;
    case REJ_NOT_FINITE: return drive.counters.rej_not_finite;
    case REJ_RANGE:      return drive.counters.rej_range;
    case REJ_STATE:      return drive.counters.rej_state;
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
    const epac_config_f32_t cfg_before = drive.cfg;
    for (size_t i = 0; i < sizeof(table) / sizeof(table[0]); i++) {
        send_setvel(1.0f, 0.0f);   /* keep the watchdog fed */
        tick();
        const uint32_t rejected = drive.counters.rx_rejected;
        const uint32_t kind = rej_count(table[i].kind);
        fake_hal_can_inject(&table[i].frame);
        tick();
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(rejected + 1u, drive.counters.rx_rejected, table[i].what);
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(kind + 1u, rej_count(table[i].kind), table[i].what);
        TEST_ASSERT_EQUAL_INT_MESSAGE(EPAC_STATE_OPERATION_ENABLED, drive.state, table[i].what);
        TEST_ASSERT_FLOAT_WITHIN_MESSAGE(TOL_VALUE, 1.0f, drive.app.vd_m_per_s, table[i].what);
        TEST_ASSERT_EQUAL_MEMORY_MESSAGE(&cfg_before, &drive.cfg, sizeof(cfg_before), table[i].what);
        TEST_ASSERT_TRUE_MESSAGE(isfinite(fake_hal.last_force_n), table[i].what);
    }
    /* parameter writes while enabled: refused in this state */
    send_setvel(1.0f, 0.0f);
    send_param_write(EPAC_PARAM_K, 50.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_REFUSED_IN_STATE, last_response().status);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 100.0f, drive.cfg.gains.k_per_s);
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
    fake_hal_can_inject(&other);
    fake_hal_can_inject(&ext);
    fake_hal_can_inject(&err);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, drive.state);
    TEST_ASSERT_EQUAL_UINT32(2u, drive.counters.rx_ignored);
    TEST_ASSERT_EQUAL_UINT32(1u, drive.counters.rx_error_frames);
    TEST_ASSERT_EQUAL_UINT32(0u, drive.counters.rx_rejected);
}

void test_param_read_and_write_at_tick_boundary(void)
{
    epac_can_frame_t rd = mk(NODE, EPAC_CMD_PARAM_READ, 1u);
    rd.data[0] = EPAC_PARAM_SIGMA0;
    fake_hal_can_inject(&rd);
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
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, -1.0f, drive.cfg.gains.ko_sign);
}

void test_param_write_refusals(void)
{
    epac_can_frame_t rd = mk(NODE, EPAC_CMD_PARAM_READ, 1u);
    rd.data[0] = 200u;
    fake_hal_can_inject(&rd);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_UNKNOWN_ID, last_response().status);
    send_param_write(EPAC_PARAM_DT, 0.002f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_READ_ONLY, last_response().status);
    const uint32_t not_finite = drive.counters.rej_not_finite;
    const uint32_t range = drive.counters.rej_range;
    send_param_write(EPAC_PARAM_K, NAN);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, last_response().status);
    TEST_ASSERT_EQUAL_UINT32(not_finite + 1u, drive.counters.rej_not_finite);
    send_param_write(EPAC_PARAM_SIGMA0, -1.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, last_response().status);
    send_param_write(EPAC_PARAM_FS, 10.0f);   /* f_M < f_m */
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, last_response().status);
    TEST_ASSERT_EQUAL_UINT32(range + 2u, drive.counters.rej_range);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 100.0f, drive.cfg.model.sigma0_n_per_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 200.0f, drive.cfg.model.fs_n);
    send_param_write(EPAC_PARAM_L2, 1.5f);   /* A - Lc not Hurwitz */
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, last_response().status);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.6667f, last_response().value);   /* value in force */
    send_param_write(EPAC_DPARAM_WATCHDOG_MS, 12.5f);   /* not whole ms */
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, last_response().status);
    send_param_write(EPAC_DPARAM_TELEMETRY_HZ, 5000.0f);   /* above the control rate */
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, last_response().status);
    ticks(100);   /* the next heartbeat carries the refusal flag */
    TEST_ASSERT_EQUAL_UINT8(1u, last_heartbeat().flag_param_refused);
    ticks(100);   /* and the one after it is clean again */
    TEST_ASSERT_EQUAL_UINT8(0u, last_heartbeat().flag_param_refused);
}

void test_drive_param_telemetry_rate(void)
{
    send_param_write(EPAC_DPARAM_TELEMETRY_HZ, 1000.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OK, last_response().status);
    const uint32_t before = count_tx(EPAC_CMD_TELEMETRY_A);
    ticks(100);
    TEST_ASSERT_EQUAL_UINT32(100u, count_tx(EPAC_CMD_TELEMETRY_A) - before);
    send_param_write(EPAC_DPARAM_TELEMETRY_HZ, 0.0f);   /* off */
    tick();
    const uint32_t off = count_tx(EPAC_CMD_TELEMETRY_A);
    ticks(100);
    TEST_ASSERT_EQUAL_UINT32(off, count_tx(EPAC_CMD_TELEMETRY_A));
}

void test_version(void)
{
    epac_can_frame_t q = mk(NODE, EPAC_CMD_VERSION_QUERY, 0u);
    fake_hal_can_inject(&q);
    tick();
    const epac_can_frame_t *f = last_tx(EPAC_CMD_VERSION);
    TEST_ASSERT_NOT_NULL(f);
    struct epac_can_version_t v;
    TEST_ASSERT_EQUAL_INT(0, epac_can_version_unpack(&v, f->data, f->dlc));
    TEST_ASSERT_EQUAL_UINT8(NODE, v.node_id);
    TEST_ASSERT_EQUAL_UINT8(1u, v.protocol_version);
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
    TEST_ASSERT_TRUE(drive.counters.tx_overflow > 0u);       /* telemetry did pile up */
    TEST_ASSERT_TRUE(count_tx(EPAC_CMD_TELEMETRY_A) > 0u);
}

void test_tx_overflow_counted_and_flagged(void)
{
    fake_hal.can_tx_budget = 0;   /* the bus is gone */
    ticks(300);                   /* 30 telemetry samples = 90 frames > 16 */
    TEST_ASSERT_TRUE(drive.counters.tx_overflow > 0u);
    fake_hal.can_tx_budget = -1;
    ticks(100);
    const struct epac_can_heartbeat_t hb = last_heartbeat();
    TEST_ASSERT_EQUAL_UINT16((uint16_t)drive.counters.tx_overflow, hb.tx_overflow_count);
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
            fake_hal_can_inject(&f);
            injected++;
        }
        tick();
        TEST_ASSERT_TRUE(drive.state <= EPAC_STATE_FAULT);
        TEST_ASSERT_TRUE(isfinite(fake_hal.last_force_n));
        if (drive.state != EPAC_STATE_OPERATION_ENABLED) {
            TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_force_n);
        }
    }
    const epac_drive_counters_t *c = &drive.counters;
    TEST_ASSERT_EQUAL_UINT32(injected, c->rx_frames);
    TEST_ASSERT_EQUAL_UINT32(c->rx_frames, c->rx_accepted + c->rx_rejected + c->rx_ignored +
                                               c->rx_error_frames);
    TEST_ASSERT_EQUAL_UINT32(c->rx_rejected, c->rej_dlc + c->rej_unknown + c->rej_not_finite +
                                                 c->rej_range + c->rej_state);
    TEST_ASSERT_TRUE(c->rx_rejected > FUZZ_FRAMES / 4u);   /* most random frames are bad */
    TEST_ASSERT_TRUE(c->rx_accepted > 0u);                  /* and some are valid */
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
    return UNITY_END();
}
