/*
 * test_drive_frames.c - the CAN drive's frames in simulated time against
 * the fake HAL: a table of bad frames (each rejected, counted, flagged,
 * never applied, the drive left safe), other nodes, extended ids and error
 * frames, the receive bound per tick, version, telemetry (100 Hz, one Seq
 * for A, B and C, its phase and decimation), the transmit priorities and
 * overflow (heartbeats never starved nor displaced), the port's status
 * (PortStatus, the heartbeat's port alarm) and the status snapshot
 * (epac_drive_status: what the drive does, its counters and flags, every
 * field of epac_status_fields.h written).
 *
 * The fixture (setUp's drive, inject/tick and the frame helpers, NODE) is
 * tests/support/drive_fixture.h; the drive's invariants
 * (tests/support/drive_check.h) are checked after every tick.  Frames are
 * built with the generated codec (epac_can.h), the same one the firmware
 * uses; test_codec_conformance.py holds that codec against cantools in
 * Python.  tests/test_drive_frames_robust.c runs this file
 * unchanged in the robust mode.
 */
#include <math.h>
#include <string.h>
#include "unity.h"
#include "epac/epac_drive.h"
#include "epac/epac_version.h"
#include "epac_can.h"
#include "drive_fixture.h"
#include "status_fields_table.h"

void test_bad_frames_rejected_counted_and_safe(void);
void test_other_nodes_and_extended_ids_are_ignored(void);
void test_version(void);
void test_telemetry_100_hz_shared_seq(void);
void test_heartbeat_not_starved_by_telemetry(void);
void test_tx_overflow_counted_and_flagged(void);
void test_status_snapshot_is_what_the_drive_does(void);
void test_port_status_follows_a_heartbeat_when_it_changed(void);
void test_port_alarm_flag(void);
void test_port_status_query(void);
void test_snapshot_counters_and_flags(void);
void test_rx_frames_per_tick_bounded(void);
void test_telemetry_phase_off_and_slow(void);
void test_heartbeat_never_displaced_by_answers(void);
void test_telemetry_decimation_rounds_to_nearest(void);
void test_status_copy_writes_every_listed_field(void);
void test_force_mode_follows_the_set_point_within_the_limit(void);
void test_force_mode_refusals_counted_and_safe(void);
void test_force_mode_enable_starts_at_zero_and_stops_clear_it(void);
void test_force_mode_watchdog_trips_when_set_force_stops(void);

void setUp(void)
{
    drive_fixture_set_up(EPAC_DRIVE_TEST_MODE);
}

void tearDown(void)
{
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
    case REJ_DLC:        return dut.proto.counters.rej_dlc;
    case REJ_UNKNOWN:    return dut.proto.counters.rej_unknown;
    case REJ_NOT_FINITE: return dut.proto.counters.rej_not_finite;
    case REJ_RANGE:      return dut.proto.counters.rej_range;
    case REJ_STATE:      return dut.proto.counters.rej_state;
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

static epac_can_frame_t setforce_raw(float f_n, uint8_t dlc)
{
    epac_can_frame_t f = drive_check_set_force_frame(NODE, f_n, 0.0f);
    f.dlc = dlc;
    return f;
}

static epac_can_frame_t setforce_rate_raw(float f_n, float f_rate_n_per_s)
{
    return drive_check_set_force_frame(NODE, f_n, f_rate_n_per_s);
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
        {"SetForce outside the force mode", setforce_raw(1.0f, EPAC_CAN_SET_FORCE_LENGTH), REJ_STATE},
    };
    /* running, with a set-point in force: nothing bad may change it */
    fake_hal.velocity_m_per_s = 0.5f;
    enable_and_run();
    const epac_config_f32_t cfg_before = dut.drive.app.cfg;
    for (size_t i = 0; i < sizeof(table) / sizeof(table[0]); i++) {
        send_setvel(1.0f, 0.0f);   /* keep the watchdog fed */
        tick();
        const uint32_t rejected = dut.proto.counters.rx_rejected;
        const uint32_t kind = rej_count(table[i].kind);
        inject(&table[i].frame);
        tick();
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(rejected + 1u, dut.proto.counters.rx_rejected, table[i].what);
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(kind + 1u, rej_count(table[i].kind), table[i].what);
        TEST_ASSERT_EQUAL_INT_MESSAGE(EPAC_STATE_OPERATION_ENABLED, dut.drive.state, table[i].what);
        TEST_ASSERT_FLOAT_WITHIN_MESSAGE(TOL_VALUE, 1.0f, dut.drive.app.sp.cmd_vd_m_per_s, table[i].what);
        TEST_ASSERT_EQUAL_MEMORY_MESSAGE(&cfg_before, &dut.drive.app.cfg, sizeof(cfg_before), table[i].what);
        TEST_ASSERT_TRUE_MESSAGE(isfinite(fake_hal.last_force_n), table[i].what);
    }
    /* parameter writes while enabled: refused in this state */
    send_setvel(1.0f, 0.0f);
    send_param_write(EPAC_PARAM_K, 50.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_REFUSED_IN_STATE, last_response().status);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 100.0f, dut.drive.app.cfg.gains.k_per_s);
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
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, dut.drive.state);
    TEST_ASSERT_EQUAL_UINT32(2u, dut.proto.counters.rx_ignored);
    TEST_ASSERT_EQUAL_UINT32(1u, dut.proto.counters.rx_error_frames);
    TEST_ASSERT_EQUAL_UINT32(0u, dut.proto.counters.rx_rejected);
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
    TEST_ASSERT_TRUE(dut.txq.overflow > 0u);       /* telemetry did pile up */
    TEST_ASSERT_TRUE(count_tx(EPAC_CMD_TELEMETRY_A) > 0u);
}

void test_tx_overflow_counted_and_flagged(void)
{
    fake_hal.can_tx_budget = 0;   /* the bus is gone */
    ticks(300);                   /* 30 telemetry samples = 90 frames > 16 */
    TEST_ASSERT_TRUE(dut.txq.overflow > 0u);
    fake_hal.can_tx_budget = -1;
    ticks(100);
    const struct epac_can_heartbeat_t hb = last_heartbeat();
    TEST_ASSERT_EQUAL_UINT16((uint16_t)dut.txq.overflow, hb.tx_overflow_count);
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
        epac_node_status(&dut, &st);
        TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, st.state);
        TEST_ASSERT_FLOAT_WITHIN(0.0f, fake_hal.last_cmd_n, st.u_n);
        TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.4f, st.v_m_per_s);
        TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 1.0f, st.vd_m_per_s);
        TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 2.0f, st.vd_dot_m_per_s2);
        TEST_ASSERT_FLOAT_WITHIN(0.0f, dut.drive.app.comp.out.alpha_hat, st.alpha_hat);
        TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.4f - st.vhat_m_per_s, st.e_o_m_per_s);
        TEST_ASSERT_EQUAL_UINT32(dut.drive.tick_count, st.tick_count);
    }
}

/* ---- the port's status ----------------------------------------------------------- */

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
    epac_node_status(&dut, &st);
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
    TEST_ASSERT_EQUAL_UINT32(1u, dut.proto.counters.rej_dlc);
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
    epac_node_status(&dut, &st);
    TEST_ASSERT_EQUAL_UINT32(61u, st.tick_count);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, st.state);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 5.0f, dut.drive.app.comp.force_max_n);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 5.0f, fabsf(st.u_n));
    TEST_ASSERT_TRUE(st.saturated);
    TEST_ASSERT_TRUE(dut.txq.overflow > 0u);
    TEST_ASSERT_EQUAL_UINT32(dut.txq.overflow, st.tx_overflow);
    TEST_ASSERT_EQUAL_UINT32(61u, st.app.ticks);
    TEST_ASSERT_EQUAL_UINT32(dut.drive.app.counters.sensor_faults, st.app.sensor_faults);
    TEST_ASSERT_EQUAL_UINT32(1u, st.drive.heartbeats);   /* the first tick's */
    fake_hal.can_tx_budget = -1;
    ticks(250);
    TEST_ASSERT_EQUAL_UINT32(dut.drive.counters.heartbeats, count_tx(EPAC_CMD_HEARTBEAT));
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
    TEST_ASSERT_EQUAL_UINT32(EPAC_RX_MAX_PER_TICK, dut.proto.counters.rx_frames);
    tick();
    TEST_ASSERT_EQUAL_UINT32(EPAC_RX_MAX_PER_TICK + 8u, dut.proto.counters.rx_frames);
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
    TEST_ASSERT_EQUAL_UINT32(0u, dut.drive.counters.telemetry_samples);
    fake_hal_reset();
    dcfg.telemetry_hz = 0.05f;
    reinit();
    ticks(20000);
    TEST_ASSERT_EQUAL_UINT32(1u, count_tx(EPAC_CMD_TELEMETRY_A));
    tick();
    TEST_ASSERT_EQUAL_UINT32(2u, count_tx(EPAC_CMD_TELEMETRY_A));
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
    TEST_ASSERT_EQUAL_UINT32(2u * (32u - EPAC_TXQ_LEN), dut.txq.overflow);
    TEST_ASSERT_EQUAL_UINT32(2u * 16u + 2u * EPAC_TXQ_LEN, count_tx(EPAC_CMD_PARAM_RESPONSE));
    TEST_ASSERT_EQUAL_UINT8(1u, last_heartbeat().flag_tx_overflow);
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
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_write(&dut.drive, EPAC_PARAM_TELEMETRY_HZ,
                                                              cases[i].hz, NULL));
        TEST_ASSERT_EQUAL_UINT32(cases[i].every, dut.drive.telemetry_decim);
    }
    TEST_ASSERT_EQUAL_INT(EPAC_OK,
                          epac_drive_param_write(&dut.drive, EPAC_PARAM_TELEMETRY_HZ, 600.0f, NULL));
    const uint32_t before = count_tx(EPAC_CMD_TELEMETRY_A);
    ticks(600);
    TEST_ASSERT_EQUAL_UINT32(300u, count_tx(EPAC_CMD_TELEMETRY_A) - before);
}

/* epac_node_status (the drive's copy and the link's counters) writes every
 * field of the list (epac_status_fields.h): over a pattern no field holds
 * after init, no listed member keeps it. */
void test_status_copy_writes_every_listed_field(void)
{
    epac_drive_status_t st;
    memset(&st, 0xA5, sizeof(st));
    epac_node_status(&dut, &st);
    int checked = 0;
    const char *left = status_field_left_as(&st, 0xA5u, &checked);
    TEST_ASSERT_TRUE_MESSAGE(left == NULL, left != NULL ? left : "");
    TEST_ASSERT_EQUAL_INT(63, checked);   /* every field but the 4 padding bytes */
}


/* ---- the force mode ---------------------------------------------------------- */

/* The fixture's drive in the force mode, enabled: OperationEnabled at 0 N. */
static void force_mode_enabled(void)
{
    cfg.mode = EPAC_MODE_FORCE;
    reinit();
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_force_n);
}

/* The force is the set-point of the last SetForce, from the next tick on;
 * beyond force_max (500 N) it is the limit, counted and flagged as a
 * saturation (the heartbeat's Saturated, TelemetryD's FlagSaturated);
 * TelemetryA's Vd is 0 (no velocity set-point), TelemetryB's U the force. */
void test_force_mode_follows_the_set_point_within_the_limit(void)
{
    fake_hal.velocity_m_per_s = 0.2f;
    force_mode_enabled();
    static const float fd[] = {12.5f, -3.0f, 0.0f, 499.0f, -499.99f};
    for (size_t i = 0; i < sizeof(fd) / sizeof(fd[0]); i++) {
        send_force(fd[i], EPAC_CAN_SET_FORCE_LENGTH);
        tick();
        TEST_ASSERT_FLOAT_WITHIN(0.0f, fd[i], fake_hal.last_force_n);
        TEST_ASSERT_FALSE(dut.drive.app.comp.out.saturated);
    }
    TEST_ASSERT_EQUAL_UINT32(0u, dut.drive.app.comp.counters.saturations);
    send_force(2000.0f, EPAC_CAN_SET_FORCE_LENGTH);
    tick();
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 500.0f, fake_hal.last_force_n);
    send_force(-1.0e6f, EPAC_CAN_SET_FORCE_LENGTH);   /* the DBC's end */
    tick();
    TEST_ASSERT_FLOAT_WITHIN(0.0f, -500.0f, fake_hal.last_force_n);
    TEST_ASSERT_EQUAL_UINT32(2u, dut.drive.app.comp.counters.saturations);
    epac_drive_sample_t s;
    epac_drive_sample(&dut.drive, &s);
    TEST_ASSERT_TRUE(s.saturated);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, -500.0f, s.u_n);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, s.vd_m_per_s);
    TEST_ASSERT_FALSE(s.setpoint_limited);
    /* held until the next SetForce (fed within the watchdog) */
    for (int n = 0; n < 120; n++) {
        if (n % 50 == 0) {
            send_force(-1.0e6f, EPAC_CAN_SET_FORCE_LENGTH);
        }
        tick();
        TEST_ASSERT_FLOAT_WITHIN(0.0f, -500.0f, fake_hal.last_force_n);
    }
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    const struct epac_can_heartbeat_t hb = last_heartbeat();
    TEST_ASSERT_EQUAL_UINT8(1u, hb.flag_saturated);
    TEST_ASSERT_EQUAL_UINT8(0u, hb.flag_rx_rejected);
    const epac_can_frame_t *a = last_tx(EPAC_CMD_TELEMETRY_A);
    const epac_can_frame_t *b = last_tx(EPAC_CMD_TELEMETRY_B);
    TEST_ASSERT_NOT_NULL(a);
    TEST_ASSERT_NOT_NULL(b);
    struct epac_can_telemetry_a_t ta;
    struct epac_can_telemetry_b_t tb;
    TEST_ASSERT_EQUAL_INT(0, epac_can_telemetry_a_unpack(&ta, a->data, a->dlc));
    TEST_ASSERT_EQUAL_INT(0, epac_can_telemetry_b_unpack(&tb, b->data, b->dlc));
    TEST_ASSERT_EQUAL_INT(0, (int)ta.vd);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, -500.0f, tb.u);
    TEST_ASSERT_EQUAL_UINT32(0u, dut.proto.counters.rx_rejected);
}

/* In the force mode, every bad SetForce and every SetVelocity is refused,
 * counted by its reason, flagged in the next heartbeat, and changes
 * nothing: not the force set-point, not the force, not the state. */
void test_force_mode_refusals_counted_and_safe(void)
{
    fake_hal.velocity_m_per_s = 0.1f;
    force_mode_enabled();
    const bad_frame_t table[] = {
        {"SetForce DLC 3", setforce_raw(1.0f, 3u), REJ_DLC},
        {"SetForce DLC 4 (protocol 6's, no rate)", setforce_raw(1.0f, 4u), REJ_DLC},
        {"SetForce DLC 0", setforce_raw(1.0f, 0u), REJ_DLC},
        {"SetForce NaN", setforce_raw(NAN, EPAC_CAN_SET_FORCE_LENGTH), REJ_NOT_FINITE},
        {"SetForce +Inf", setforce_raw(INFINITY, EPAC_CAN_SET_FORCE_LENGTH), REJ_NOT_FINITE},
        {"SetForce -Inf", setforce_raw(-INFINITY, EPAC_CAN_SET_FORCE_LENGTH), REJ_NOT_FINITE},
        {"SetForce 2e6 N", setforce_raw(2.0e6f, EPAC_CAN_SET_FORCE_LENGTH), REJ_RANGE},
        {"SetForce -1.5e6 N", setforce_raw(-1.5e6f, EPAC_CAN_SET_FORCE_LENGTH), REJ_RANGE},
        {"SetForce rate NaN", setforce_rate_raw(1.0f, NAN), REJ_NOT_FINITE},
        {"SetForce rate -Inf", setforce_rate_raw(1.0f, -INFINITY), REJ_NOT_FINITE},
        {"SetForce rate 2e8 N/s", setforce_rate_raw(1.0f, 2.0e8f), REJ_RANGE},
        {"SetForce rate -1 N/s", setforce_rate_raw(1.0f, -1.0f), REJ_RANGE},
        {"SetVelocity in the force mode", setvel_raw(0.5f, 0.0f, 8u), REJ_STATE},
        {"broadcast SetForce", mk(EPAC_NODE_BROADCAST, EPAC_CMD_SET_FORCE, EPAC_CAN_SET_FORCE_LENGTH), REJ_UNKNOWN},
    };
    for (size_t i = 0; i < sizeof(table) / sizeof(table[0]); i++) {
        send_force(40.0f, EPAC_CAN_SET_FORCE_LENGTH);   /* keep the watchdog fed */
        tick();
        const uint32_t rejected = dut.proto.counters.rx_rejected;
        const uint32_t kind = rej_count(table[i].kind);
        const uint32_t stamp = dut.drive.last_setvel_us;
        inject(&table[i].frame);
        tick();
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(rejected + 1u, dut.proto.counters.rx_rejected, table[i].what);
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(kind + 1u, rej_count(table[i].kind), table[i].what);
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(stamp, dut.drive.last_setvel_us, table[i].what);
        TEST_ASSERT_EQUAL_INT_MESSAGE(EPAC_STATE_OPERATION_ENABLED, dut.drive.state, table[i].what);
        TEST_ASSERT_FLOAT_WITHIN_MESSAGE(0.0f, 40.0f, dut.drive.app.fd_n, table[i].what);
        TEST_ASSERT_FLOAT_WITHIN_MESSAGE(0.0f, 40.0f, fake_hal.last_force_n, table[i].what);
    }
    /* the API refuses the same, by status */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_FINITE, epac_drive_set_force(&dut.drive, NAN, 0.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE, epac_drive_set_velocity(&dut.drive, 0.1f, 0.0f));
    for (int n = 0; n < 100; n++) {
        send_force(40.0f, EPAC_CAN_SET_FORCE_LENGTH);
        tick();
    }
    const struct epac_can_heartbeat_t hb = last_heartbeat();
    TEST_ASSERT_EQUAL_UINT32(sizeof(table) / sizeof(table[0]), hb.rx_error_count);
    TEST_ASSERT_EQUAL_UINT8(1u, hb.flag_rx_rejected);
    TEST_ASSERT_EQUAL_UINT32(sizeof(table) / sizeof(table[0]), dut.proto.counters.rx_rejected);
}

/* Set-point safety: a SetForce while disabled is refused (state), so an
 * Enable starts at 0 N, never at an old set-point; a Disable, a fault and
 * ClearFault leave f_d at 0, and the next Enable starts at 0 N again. */
void test_force_mode_enable_starts_at_zero_and_stops_clear_it(void)
{
    cfg.mode = EPAC_MODE_FORCE;
    reinit();
    send_force(30.0f, EPAC_CAN_SET_FORCE_LENGTH);
    tick();
    TEST_ASSERT_EQUAL_UINT32(1u, dut.proto.counters.rej_state);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE, epac_drive_set_force(&dut.drive, 30.0f, 0.0f));
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_force_n);
    send_force(30.0f, EPAC_CAN_SET_FORCE_LENGTH);
    tick();
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 30.0f, fake_hal.last_force_n);
    /* Disable (category 0 here): 0 N, f_d cleared, a new Enable at 0 N */
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_DISABLE_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, dut.drive.state);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, dut.drive.app.fd_n);
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    tick();
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_force_n);
    /* a fault (overspeed) and ClearFault: the same */
    send_force(-30.0f, EPAC_CAN_SET_FORCE_LENGTH);
    tick();
    TEST_ASSERT_FLOAT_WITHIN(0.0f, -30.0f, fake_hal.last_force_n);
    fake_hal.velocity_m_per_s = 3.0f;   /* > 1.25 v_max */
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_OVERSPEED, dut.drive.fault);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_force_n);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, dut.drive.app.fd_n);
    fake_hal.velocity_m_per_s = 0.0f;
    send_force(-30.0f, EPAC_CAN_SET_FORCE_LENGTH);   /* refused: Fault */
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_force_n);
    TEST_ASSERT_EQUAL_UINT32(2u, dut.proto.counters.rej_state);
}

/* An accepted SetForce feeds the watchdog as SetVelocity does: a stream
 * keeps the drive enabled, silence for watchdog_ms faults it (category 0
 * here: 0 N in that very tick). */
void test_force_mode_watchdog_trips_when_set_force_stops(void)
{
    force_mode_enabled();
    for (int n = 0; n < 300; n++) {
        send_force(10.0f, EPAC_CAN_SET_FORCE_LENGTH);
        tick();
    }
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    int n = 0;
    while (dut.drive.state == EPAC_STATE_OPERATION_ENABLED && n < 200) {
        tick();
        n++;
    }
    TEST_ASSERT_EQUAL_INT(100, n);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_WATCHDOG, dut.drive.fault);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_force_n);
    TEST_ASSERT_EQUAL_UINT32(1u, dut.drive.counters.watchdog_trips);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_bad_frames_rejected_counted_and_safe);
    RUN_TEST(test_other_nodes_and_extended_ids_are_ignored);
    RUN_TEST(test_version);
    RUN_TEST(test_telemetry_100_hz_shared_seq);
    RUN_TEST(test_heartbeat_not_starved_by_telemetry);
    RUN_TEST(test_tx_overflow_counted_and_flagged);
    RUN_TEST(test_status_snapshot_is_what_the_drive_does);
    RUN_TEST(test_port_status_follows_a_heartbeat_when_it_changed);
    RUN_TEST(test_port_alarm_flag);
    RUN_TEST(test_port_status_query);
    RUN_TEST(test_snapshot_counters_and_flags);
    RUN_TEST(test_rx_frames_per_tick_bounded);
    RUN_TEST(test_telemetry_phase_off_and_slow);
    RUN_TEST(test_heartbeat_never_displaced_by_answers);
    RUN_TEST(test_telemetry_decimation_rounds_to_nearest);
    RUN_TEST(test_status_copy_writes_every_listed_field);
    RUN_TEST(test_force_mode_follows_the_set_point_within_the_limit);
    RUN_TEST(test_force_mode_refusals_counted_and_safe);
    RUN_TEST(test_force_mode_enable_starts_at_zero_and_stops_clear_it);
    RUN_TEST(test_force_mode_watchdog_trips_when_set_force_stops);
    return UNITY_END();
}
