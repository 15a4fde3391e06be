/*
 * test_drive_params.c - the CAN drive's parameters in simulated time against
 * the fake HAL: ParamRead and ParamWrite at the tick boundary, the refusals
 * (unknown, read-only, out of range, not finite, in the wrong state; a
 * write that cannot be applied changes nothing), the floors of gains and
 * model parameters, the telemetry rate and rob_vel_avg as parameters, the
 * port's force limit at init, and the parameter store (ParamSave,
 * ParamLoad, the load at init: all or nothing, defaults when the record is
 * bad, never written while enabled) against the fake's RAM store; the
 * reasons of refusals (ParamRefusal: the constraint and its bound), atomic
 * parameter sets (ParamStage, ParamCommit: all or nothing, order-proof,
 * every interleaving with its status and counter) and the factory reset.
 *
 * The fixture (setUp's drive, inject/tick and the frame helpers, NODE) is
 * tests/support/drive_fixture.h; the drive's invariants
 * (tests/support/drive_check.h) are checked after every tick.  Frames are
 * built with the generated codec (epac_can.h), the same one the firmware
 * uses; test_codec_conformance.py holds that codec against cantools in
 * Python.  tests/test_drive_params_robust.c runs this file
 * unchanged in the robust mode.
 */
#include <math.h>
#include <string.h>
#include "unity.h"
#include "epac/epac_drive.h"
#include "epac/epac_pstore.h"
#include "epac_can.h"
#include "drive_fixture.h"

void test_param_read_and_write_at_tick_boundary(void);
void test_param_write_refusals(void);
void test_drive_param_telemetry_rate(void);
void test_regress_param_write_and_enable_in_one_tick(void);
void test_velocity_kind_written_over_can(void);
void test_regress_tiny_telemetry_rate_refused(void);
void test_param_save_and_load_round_trip(void);
void test_param_store_never_written_while_enabled(void);
void test_boot_with_a_corrupt_record_keeps_the_defaults_and_says_so(void);
void test_boot_record_is_all_or_nothing(void);
void test_store_absent_empty_and_failing(void);
void test_drive_setting_write_keeps_the_application(void);
void test_write_that_cannot_be_applied_changes_nothing(void);
void test_init_refuses_a_port_limit_it_cannot_use(void);
void test_negligible_gains_refused(void);
void test_atomic_set_is_all_or_nothing_and_order_proof(void);
void test_stiff_bristles_run_in_the_modes_without_the_observer(void);
void test_stage_interleavings(void);
void test_node_reset_mid_stage(void);
void test_stage_more_than_there_are_parameters(void);
void test_stale_stage_expires(void);
void test_factory_defaults(void);

void setUp(void)
{
    drive_fixture_set_up(EPAC_DRIVE_TEST_MODE);
}

void tearDown(void)
{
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
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 50.0f, dut.drive.app.comp.controller.k_per_s);
    TEST_ASSERT_EQUAL_UINT32(1u, dut.drive.counters.param_writes);
    /* and the ko_sign switch is a parameter like the others */
    send_param_write(EPAC_PARAM_KO_SIGN, -1.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OK, last_response().status);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, -1.0f, dut.drive.app.cfg.gains.ko_sign);
}

/* The observer's bounds (A - Lc Hurwitz, its accuracy limit) and the
 * adaptation loop's (N_a < 1) hold the modes that run eqs. (14) and (17)
 * (epac_mode_runs_observer): a test of the refusals they make runs the
 * drive in the paper's mode; in those modes already, nothing is written. */
static void run_an_observer_mode(void)
{
    if (!epac_mode_runs_observer(dut.drive.app.cfg.mode)) {
        send_param_write(EPAC_PARAM_MODE, (float)EPAC_MODE_ADAPTIVE);
        tick();
        TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OK, last_response().status);
    }
    TEST_ASSERT_TRUE(epac_mode_runs_observer(dut.drive.app.cfg.mode));
}

void test_param_write_refusals(void)
{
    run_an_observer_mode();   /* the observer's bounds among the refusals */
    epac_can_frame_t rd = mk(NODE, EPAC_CMD_PARAM_READ, 1u);
    rd.data[0] = 200u;
    inject(&rd);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_UNKNOWN_ID, last_response().status);
    send_param_write(EPAC_PARAM_DT, 0.002f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_READ_ONLY, last_response().status);
    const uint32_t not_finite = dut.proto.counters.rej_not_finite;
    const uint32_t range = dut.proto.counters.rej_range;
    send_param_write(EPAC_PARAM_K, NAN);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, last_response().status);
    expect_refusal(EPAC_PARAM_K, EPAC_PSTATUS_OUT_OF_RANGE, EPAC_CONSTRAINT_FINITE, 0.0f);
    TEST_ASSERT_EQUAL_UINT32(not_finite + 1u, dut.proto.counters.rej_not_finite);
    send_param_write(EPAC_PARAM_SIGMA0, -1.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, last_response().status);
    expect_refusal(EPAC_PARAM_SIGMA0, EPAC_PSTATUS_OUT_OF_RANGE, EPAC_CONSTRAINT_MIN, 1.0e-3f);
    send_param_write(EPAC_PARAM_FS, 10.0f);   /* f_M < f_m */
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_INCONSISTENT, last_response().status);
    expect_refusal(EPAC_PARAM_FS, EPAC_PSTATUS_INCONSISTENT, EPAC_CONSTRAINT_FS_GE_FC, 50.0f);
    TEST_ASSERT_EQUAL_UINT32(range + 2u, dut.proto.counters.rej_range);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 100.0f, dut.drive.app.cfg.model.sigma0_n_per_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 200.0f, dut.drive.app.cfg.model.fs_n);
    send_param_write(EPAC_PARAM_L2, 1.5f);   /* A - Lc not Hurwitz */
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_UNSTABLE, last_response().status);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.6667f, last_response().value);   /* value in force */
    expect_refusal(EPAC_PARAM_L2, EPAC_PSTATUS_UNSTABLE, EPAC_CONSTRAINT_OBSERVER_L2, 1.0f);
    send_param_write(EPAC_PARAM_WATCHDOG_MS, 12.5f);   /* not whole ms */
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, last_response().status);
    expect_refusal(EPAC_PARAM_WATCHDOG_MS, EPAC_PSTATUS_OUT_OF_RANGE, EPAC_CONSTRAINT_INTEGER,
                   0.0f);
    send_param_write(EPAC_PARAM_TELEMETRY_HZ, 5000.0f);   /* above the control rate */
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, last_response().status);
    expect_refusal(EPAC_PARAM_TELEMETRY_HZ, EPAC_PSTATUS_OUT_OF_RANGE,
                   EPAC_CONSTRAINT_TELEMETRY_RATE, 1000.0f);
    /* a coupled bound names the parameter it bounds, with the bound: gamma
     * 150 with m 2 breaks N_a < 1 */
    send_param_write(EPAC_PARAM_MASS, 2.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OK, last_response().status);
    send_param_write(EPAC_PARAM_GAMMA, 150.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_UNSTABLE, last_response().status);
    {
        epac_config_f32_t c2 = dut.drive.app.cfg;
        c2.gains.gamma = 150.0f;
        const float bound = 150.0f / epac_config_adapt_loop_number(&c2);
        expect_refusal(EPAC_PARAM_GAMMA, EPAC_PSTATUS_UNSTABLE, EPAC_CONSTRAINT_ADAPT_LOOP, bound);
        c2.gains.gamma = 0.999f * bound;   /* just inside: accepted */
        TEST_ASSERT_TRUE(epac_config_adapt_loop_number(&c2) < 1.0f);
        c2.gains.gamma = 1.001f * bound;
        TEST_ASSERT_TRUE(epac_config_adapt_loop_number(&c2) > 1.0f);
    }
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

/* A ParamWrite and an Enable handled in the same tick.  The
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
        TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
        TEST_ASSERT_TRUE(dut.drive.app.enabled);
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
        TEST_ASSERT_EQUAL_INT(steps[i].mean, dut.drive.app.comp.robust.vel_avg);
        TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
        /* while enabled: refused, and the running compensator keeps its kind */
        send_param_write(EPAC_PARAM_ROB_VEL_AVG, steps[i].mean ? 0.0f : 1.0f);
        send_setvel(0.5f, 0.0f);
        tick();
        TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_REFUSED_IN_STATE, last_response().status);
        TEST_ASSERT_EQUAL_INT(steps[i].mean, dut.drive.app.comp.robust.vel_avg);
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
    TEST_ASSERT_TRUE(dut.drive.app.comp.robust.vel_avg);
}

/* A telemetry_hz so small that its tick count overflows uint32 is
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
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_read(&dut.drive, id, &v));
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
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&dut, &cfg, &dcfg, NULL));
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
    epac_node_status(&dut, &st);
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
    TEST_ASSERT_EQUAL_UINT32(1u, dut.proto.counters.rej_state);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    send_setvel(1.0f, 0.0f);
    send_store_op(EPAC_CMD_PARAM_LOAD);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_REFUSED_IN_STATE, last_store_response().status);
    (void)heartbeats_until_next();
    TEST_ASSERT_EQUAL_UINT8(1u, last_heartbeat().flag_param_refused);
    /* in Fault too (only SwitchOnDisabled writes) */
    ticks(150);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE, epac_drive_param_save(&dut.drive, NULL));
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
    TEST_ASSERT_EQUAL_UINT32(1u, dut.proto.counters.rej_dlc);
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
    epac_node_status(&dut, &st);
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
        {"unstable ki (validation)", {{EPAC_PARAM_K, 50.0f}, {EPAC_PARAM_KI, 1.0e7f}}, EPAC_PARAM_KI},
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
        epac_node_status(&dut, &st);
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
    TEST_ASSERT_EQUAL_UINT32(0u, dut.proto.counters.rx_rejected);   /* answered, not refused */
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
    epac_node_status(&dut, &st);
    TEST_ASSERT_EQUAL_UINT32(0u, st.drive.param_saves);
    /* ... or to read at boot: IoError, the defaults, the flag */
    fake_hal.store_write_status = EPAC_OK;
    const epac_pstore_entry_t e[1] = {{EPAC_PARAM_K, 50.0f}};
    store_record(e, 1u);
    reboot();
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 50.0f, param_value(EPAC_PARAM_K));
    fake_hal.store_read_status = EPAC_ERR_INPUT;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&dut, &cfg, &dcfg, NULL));
    epac_node_status(&dut, &st);
    TEST_ASSERT_EQUAL_INT(EPAC_STORE_IO_ERROR, st.store_boot.result);
    TEST_ASSERT_TRUE(st.store_bad);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, cfg.gains.k_per_s, param_value(EPAC_PARAM_K));
    /* a store that holds no record where the port says there is one */
    fake_hal.store_read_status = EPAC_OK;
    memset(fake_hal.store, 0xFF, 64u);
    fake_hal.store_len = 64u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&dut, &cfg, &dcfg, NULL));
    epac_node_status(&dut, &st);
    TEST_ASSERT_EQUAL_INT(EPAC_STORE_CORRUPT, st.store_boot.result);
    TEST_ASSERT_TRUE(st.store_bad);
}

/* Writing a drive setting (heartbeat_ms) does not rebuild the application;
 * a compensator parameter does (the new gain in force), and the counters
 * count on through both: they count since init, not since the last write
 * (a fault counted before a write stays counted). */
void test_drive_setting_write_keeps_the_application(void)
{
    ticks(10);
    TEST_ASSERT_EQUAL_UINT32(10u, dut.drive.app.counters.ticks);
    TEST_ASSERT_EQUAL_INT(EPAC_OK,
                          epac_drive_param_write(&dut.drive, EPAC_PARAM_HEARTBEAT_MS, 200.0f, NULL));
    TEST_ASSERT_EQUAL_UINT32(10u, dut.drive.app.counters.ticks);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 100.0f, dut.drive.app.comp.controller.k_per_s);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_write(&dut.drive, EPAC_PARAM_K, 50.0f, NULL));
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 50.0f, dut.drive.app.comp.controller.k_per_s);
    TEST_ASSERT_EQUAL_UINT32(10u, dut.drive.app.counters.ticks);   /* kept by the rebuild */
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
                          epac_drive_param_write(&dut.drive, EPAC_PARAM_K, 50.0f, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_FORCE_MAX, bad);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_NONE, dut.drive.fault);
    TEST_ASSERT_EQUAL_UINT32(0u, dut.drive.counters.param_writes);
    float k = 0.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_read(&dut.drive, EPAC_PARAM_K, &k));
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 100.0f, k);
    /* over CAN: PortRefused, answered with the value in force */
    send_param_write(EPAC_PARAM_K, 50.0f);
    tick();
    const struct epac_can_param_response_t r = last_response();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_PORT_REFUSED, r.status);
    expect_refusal(EPAC_PARAM_FORCE_MAX, EPAC_PSTATUS_PORT_REFUSED, EPAC_CONSTRAINT_PORT, 0.0f);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 100.0f, r.value);
    /* the port's limit back to a usable one: what follows stores and runs
     * the settings that were in force all along */
    fake_hal.force_limit_n = INFINITY;
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_save(&dut.drive, NULL));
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
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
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
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_read(&dut.drive, ids[i], &before));
        send_param_write((uint8_t)ids[i], 1.0e-38f);
        tick();
        const struct epac_can_param_response_t r = last_response();
        TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OUT_OF_RANGE, r.status);
        TEST_ASSERT_FLOAT_WITHIN(0.0f, before, r.value);
        const epac_param_info_t *info = epac_param_info(ids[i]);
        TEST_ASSERT_TRUE(info->min > 1.0e-30f);
    }
    TEST_ASSERT_EQUAL_UINT32(0u, dut.drive.counters.param_writes);
}

/* ---- atomic parameter sets (ParamStage, ParamCommit) -------------------------------- */

/* The settings in force, to compare bit for bit ("exactly as it was"). */
static epac_settings_t settings_now(void)
{
    epac_settings_t st;
    memset(&st, 0, sizeof(st));
    epac_drive_settings(&dut.drive, &st);
    return st;
}

static void expect_settings(const epac_settings_t *want)
{
    const epac_settings_t now = settings_now();
    TEST_ASSERT_EQUAL_MEMORY(want, &now, sizeof(now));
}

static void expect_commit(uint8_t op, uint8_t status, uint8_t count, uint8_t constraint)
{
    const struct epac_can_param_commit_response_t r = last_commit_response();
    TEST_ASSERT_EQUAL_UINT8(op, r.op);
    TEST_ASSERT_EQUAL_UINT8(status, r.status);
    TEST_ASSERT_EQUAL_UINT8(count, r.count);
    TEST_ASSERT_EQUAL_UINT8(constraint, r.constraint);
}

/* Begin and one tick: a stage is open. */
static void begin_stage(void)
{
    send_param_commit(EPAC_COMMIT_OP_BEGIN, 0u);
    tick();
    expect_commit(EPAC_COMMIT_OP_BEGIN, EPAC_PSTATUS_OK, 0u, EPAC_CONSTRAINT_NONE);
    TEST_ASSERT_TRUE(dut.drive.stage.open);
}

static void stage(uint8_t id, float value, uint8_t status)
{
    send_param_stage(id, value);
    tick();
    const struct epac_can_param_response_t r = last_response();
    TEST_ASSERT_EQUAL_UINT8(id, r.param_id);
    TEST_ASSERT_EQUAL_UINT8(EPAC_POP_STAGE, r.op);
    TEST_ASSERT_EQUAL_UINT8(status, r.status);
    if (status == EPAC_PSTATUS_OK) {
        TEST_ASSERT_FLOAT_WITHIN(0.0f, value, r.value);   /* the value staged */
    }
}

/* With gamma at 150 (stable with m = 10),
 * writing m = 2 alone is refused, naming gamma and its bound; staged, the
 * order does not matter: m and gamma commit together. A set whose whole is
 * unstable is refused by one answer that names gamma and the bound, and
 * leaves every setting exactly as it was. */
/* Bristles too stiff for the paper's explicit observer at 1 ms (σ0 = 5e6
 * N/m: dt |M(q)| far above 2) are refused in the modes that run it, and run
 * in the robust, PI and force modes; a later write of an observer mode over
 * them is refused, naming dt and the observer's bound, and leaves the mode
 * and the model as they were. */
void test_stiff_bristles_run_in_the_modes_without_the_observer(void)
{
    static const epac_mode_t observer_modes[] = {EPAC_MODE_ADAPTIVE, EPAC_MODE_VISCOUS,
                                                 EPAC_MODE_NONE};
    run_an_observer_mode();
    send_param_write(EPAC_PARAM_SIGMA0, 5.0e6f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_UNSTABLE, last_response().status);
    TEST_ASSERT_EQUAL_UINT8(EPAC_CONSTRAINT_OBSERVER_STEP, last_refusal().constraint);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 100.0f, dut.drive.app.cfg.model.sigma0_n_per_m);

    send_param_write(EPAC_PARAM_MODE, (float)EPAC_MODE_ROBUST);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OK, last_response().status);
    send_param_write(EPAC_PARAM_SIGMA0, 5.0e6f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OK, last_response().status);
    TEST_ASSERT_FLOAT_WITHIN(1.0f, 5.0e6f, dut.drive.app.cfg.model.sigma0_n_per_m);
    TEST_ASSERT_FLOAT_WITHIN(1.0f, 5.0e6f, dut.drive.app.comp.robust.theta0[EPAC_ROB_SIGMA0]);
    const epac_settings_t before = settings_now();
    for (size_t i = 0; i < sizeof(observer_modes) / sizeof(observer_modes[0]); i++) {
        send_param_write(EPAC_PARAM_MODE, (float)observer_modes[i]);
        tick();
        TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_UNSTABLE, last_response().status);
        const struct epac_can_param_refusal_t f = last_refusal();
        TEST_ASSERT_EQUAL_UINT8(EPAC_PARAM_DT, f.param_id);
        TEST_ASSERT_EQUAL_UINT8(EPAC_CONSTRAINT_OBSERVER_STEP, f.constraint);
        TEST_ASSERT_TRUE(f.bound > 0.0f && f.bound < 1.0e-3f);
        expect_settings(&before);
    }
    const epac_mode_t other[] = {EPAC_MODE_PI, EPAC_MODE_FORCE, EPAC_MODE_ROBUST};
    for (size_t i = 0; i < sizeof(other) / sizeof(other[0]); i++) {
        send_param_write(EPAC_PARAM_MODE, (float)other[i]);
        tick();
        TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OK, last_response().status);
        TEST_ASSERT_EQUAL_INT(other[i], dut.drive.app.cfg.mode);
    }
}

void test_atomic_set_is_all_or_nothing_and_order_proof(void)
{
    run_an_observer_mode();
    send_param_write(EPAC_PARAM_GAMMA, 150.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OK, last_response().status);
    const epac_settings_t before = settings_now();
    send_param_write(EPAC_PARAM_MASS, 2.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_UNSTABLE, last_response().status);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 10.0f, last_response().value);   /* m in force */
    epac_config_f32_t c2 = dut.drive.app.cfg;
    c2.model.mass_kg = 2.0f;
    const float bound = 150.0f / epac_config_adapt_loop_number(&c2);
    expect_refusal(EPAC_PARAM_GAMMA, EPAC_PSTATUS_UNSTABLE, EPAC_CONSTRAINT_ADAPT_LOOP, bound);
    expect_settings(&before);

    /* staged, m before gamma, an unstable whole: refused, nothing changed */
    const uint32_t writes = dut.drive.counters.param_writes;
    begin_stage();
    stage(EPAC_PARAM_MASS, 2.0f, EPAC_PSTATUS_OK);
    stage(EPAC_PARAM_K, 50.0f, EPAC_PSTATUS_OK);
    expect_settings(&before);   /* nothing in force before the commit */
    send_param_commit(EPAC_COMMIT_OP_COMMIT, 2u);
    tick();
    const struct epac_can_param_commit_response_t r = last_commit_response();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_UNSTABLE, r.status);
    TEST_ASSERT_EQUAL_UINT8(EPAC_PARAM_GAMMA, r.bad_param_id);
    TEST_ASSERT_EQUAL_UINT8(EPAC_CONSTRAINT_ADAPT_LOOP, r.constraint);
    c2.gains.k_per_s = 50.0f;
    const float bound2 = 150.0f / epac_config_adapt_loop_number(&c2);
    TEST_ASSERT_FLOAT_WITHIN(1.0e-6f * bound2, bound2, r.bound);
    expect_settings(&before);
    TEST_ASSERT_EQUAL_UINT32(writes, dut.drive.counters.param_writes);
    TEST_ASSERT_FALSE(dut.drive.stage.open);   /* a commit closes it either way */
    TEST_ASSERT_EQUAL_UINT32(1u, dut.drive.stage.counters.refused);

    /* m before gamma, a stable whole: both in force, one rebuild */
    begin_stage();
    stage(EPAC_PARAM_MASS, 2.0f, EPAC_PSTATUS_OK);
    stage(EPAC_PARAM_GAMMA, 0.004f, EPAC_PSTATUS_OK);
    send_param_commit(EPAC_COMMIT_OP_COMMIT, 2u);
    tick();
    expect_commit(EPAC_COMMIT_OP_COMMIT, EPAC_PSTATUS_OK, 2u, EPAC_CONSTRAINT_NONE);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 2.0f, dut.drive.app.cfg.model.mass_kg);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.004f, dut.drive.app.cfg.gains.gamma);
    TEST_ASSERT_EQUAL_UINT32(writes + 2u, dut.drive.counters.param_writes);
    TEST_ASSERT_EQUAL_UINT32(1u, dut.drive.stage.counters.commits);
}

/* Each interleaving has one outcome, a status and a counter:
 * Enable while staged discards the stage (a later Commit: NoStage,
 * StageLeftState); a ParamWrite, a ParamLoad, Defaults and a second Begin
 * while staged are refused (StageOpen); ParamSave and reads are not; two
 * Commits: the second finds none (StageClosed); an Abort discards it
 * (StageAborted); a Commit whose count differs (a ParamStage lost or
 * refused) is refused and closes the stage. */
void test_stage_interleavings(void)
{
    fake_hal.store_present = true;
    const epac_settings_t before = settings_now();
    /* Enable while staged */
    begin_stage();
    stage(EPAC_PARAM_K, 50.0f, EPAC_PSTATUS_OK);
    enable_and_run();
    TEST_ASSERT_FALSE(dut.drive.stage.open);
    TEST_ASSERT_EQUAL_UINT32(1u, dut.drive.stage.counters.state_discards);
    send_param_commit(EPAC_COMMIT_OP_COMMIT, 1u);
    tick();
    expect_commit(EPAC_COMMIT_OP_COMMIT, EPAC_PSTATUS_NO_STAGE, 0u,
                  EPAC_CONSTRAINT_STAGE_LEFT_STATE);
    send_param_commit(EPAC_COMMIT_OP_BEGIN, 0u);   /* and none opens while enabled */
    tick();
    expect_commit(EPAC_COMMIT_OP_BEGIN, EPAC_PSTATUS_REFUSED_IN_STATE, 0u, EPAC_CONSTRAINT_NONE);
    send_param_stage(EPAC_PARAM_K, 50.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_NO_STAGE, last_response().status);
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_DISABLE_CHOICE);
    tick();
    expect_settings(&before);

    /* what a stage refuses and what it allows */
    begin_stage();
    stage(EPAC_PARAM_K, 50.0f, EPAC_PSTATUS_OK);
    send_param_write(EPAC_PARAM_SIGMA2, 0.5f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_STAGE_OPEN, last_response().status);
    expect_refusal(EPAC_PARAM_SIGMA2, EPAC_PSTATUS_STAGE_OPEN, EPAC_CONSTRAINT_STAGE_OPEN, 1.0f);
    send_param_commit(EPAC_COMMIT_OP_BEGIN, 0u);
    tick();
    expect_commit(EPAC_COMMIT_OP_BEGIN, EPAC_PSTATUS_STAGE_OPEN, 1u, EPAC_CONSTRAINT_STAGE_OPEN);
    send_param_commit(EPAC_COMMIT_OP_DEFAULTS, 0u);
    tick();
    expect_commit(EPAC_COMMIT_OP_DEFAULTS, EPAC_PSTATUS_STAGE_OPEN, 0u,
                  EPAC_CONSTRAINT_STAGE_OPEN);
    send_store_op(EPAC_CMD_PARAM_LOAD);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_REFUSED_IN_STATE, last_store_response().status);
    send_store_op(EPAC_CMD_PARAM_SAVE);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_OK, last_store_response().status);
    TEST_ASSERT_TRUE(dut.drive.stage.open);
    TEST_ASSERT_EQUAL_UINT32(1u, dut.drive.stage.count);
    expect_settings(&before);

    /* a count that differs: refused, closed, nothing applied */
    stage(EPAC_PARAM_SIGMA0, -1.0f, EPAC_PSTATUS_OUT_OF_RANGE);   /* refused, not staged */
    expect_refusal(EPAC_PARAM_SIGMA0, EPAC_PSTATUS_OUT_OF_RANGE, EPAC_CONSTRAINT_MIN, 1.0e-3f);
    send_param_commit(EPAC_COMMIT_OP_COMMIT, 2u);   /* the master staged two */
    tick();
    expect_commit(EPAC_COMMIT_OP_COMMIT, EPAC_PSTATUS_COUNT_MISMATCH, 1u,
                  EPAC_CONSTRAINT_STAGE_COUNT);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 1.0f, last_commit_response().bound);
    expect_settings(&before);
    /* a second commit finds no stage */
    send_param_commit(EPAC_COMMIT_OP_COMMIT, 1u);
    tick();
    expect_commit(EPAC_COMMIT_OP_COMMIT, EPAC_PSTATUS_NO_STAGE, 0u, EPAC_CONSTRAINT_STAGE_CLOSED);

    /* abort */
    begin_stage();
    stage(EPAC_PARAM_K, 50.0f, EPAC_PSTATUS_OK);
    stage(EPAC_PARAM_KI, 100.0f, EPAC_PSTATUS_OK);
    send_param_commit(EPAC_COMMIT_OP_ABORT, 0u);
    tick();
    expect_commit(EPAC_COMMIT_OP_ABORT, EPAC_PSTATUS_OK, 2u, EPAC_CONSTRAINT_NONE);
    send_param_commit(EPAC_COMMIT_OP_ABORT, 0u);
    tick();
    expect_commit(EPAC_COMMIT_OP_ABORT, EPAC_PSTATUS_NO_STAGE, 0u, EPAC_CONSTRAINT_STAGE_ABORTED);
    send_param_commit(EPAC_COMMIT_OP_COMMIT, 2u);
    tick();
    expect_commit(EPAC_COMMIT_OP_COMMIT, EPAC_PSTATUS_NO_STAGE, 0u, EPAC_CONSTRAINT_STAGE_ABORTED);
    expect_settings(&before);
    TEST_ASSERT_EQUAL_UINT32(1u, dut.drive.stage.counters.aborts);
    TEST_ASSERT_EQUAL_UINT32(0u, dut.drive.stage.counters.commits);
    TEST_ASSERT_EQUAL_UINT32(1u, dut.drive.stage.counters.refused);
    /* a frame that is no operation, and a short one: refused, no answer */
    const uint32_t answers = count_tx(EPAC_CMD_PARAM_COMMIT_RESPONSE);
    const uint32_t unknown = dut.proto.counters.rej_unknown;
    const uint32_t dlc = dut.proto.counters.rej_dlc;
    send_param_commit(4u, 0u);
    tick();
    epac_can_frame_t shortf = mk(NODE, EPAC_CMD_PARAM_COMMIT, 1u);
    inject(&shortf);
    tick();
    TEST_ASSERT_EQUAL_UINT32(answers, count_tx(EPAC_CMD_PARAM_COMMIT_RESPONSE));
    TEST_ASSERT_EQUAL_UINT32(unknown + 1u, dut.proto.counters.rej_unknown);
    TEST_ASSERT_EQUAL_UINT32(dlc + 1u, dut.proto.counters.rej_dlc);
}

/* A node reset mid-stage loses it (RAM): a Commit then finds none, and
 * says none was opened since start. */
void test_node_reset_mid_stage(void)
{
    begin_stage();
    stage(EPAC_PARAM_K, 50.0f, EPAC_PSTATUS_OK);
    drive_fixture_set_up(EPAC_DRIVE_TEST_MODE);   /* power cycled: node, fake HAL */
    send_param_commit(EPAC_COMMIT_OP_COMMIT, 1u);
    tick();
    expect_commit(EPAC_COMMIT_OP_COMMIT, EPAC_PSTATUS_NO_STAGE, 0u, EPAC_CONSTRAINT_STAGE_NEVER);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 100.0f, dut.drive.app.cfg.gains.k_per_s);
}

/* More ParamStage frames than there are parameters: a staged id takes the
 * new value (the stage never holds more than one entry per parameter, so
 * it never overflows); unknown and read-only ids are refused and not
 * staged.  Every writable parameter staged at its value in force commits
 * to exactly the settings in force. */
void test_stage_more_than_there_are_parameters(void)
{
    const epac_settings_t before = settings_now();
    begin_stage();
    uint8_t writable = 0u;
    for (int pass = 0; pass < 2; pass++) {
        for (int id = 1; id < 256; id++) {
            const epac_param_info_t *info = epac_param_info((epac_param_id_t)id);
            float v = 0.0f;
            if (info == NULL) {
                if (pass == 0 && (id == 31 || id == 45 || id == 255)) {
                    stage((uint8_t)id, 1.0f, EPAC_PSTATUS_UNKNOWN_ID);
                }
                continue;
            }
            TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_read(&dut.drive, info->id, &v));
            const bool ro = (info->flags & EPAC_PF_READ_ONLY) != 0u;
            stage((uint8_t)id, v, ro ? EPAC_PSTATUS_READ_ONLY : EPAC_PSTATUS_OK);
            if (!ro && pass == 0) {
                writable++;
            }
        }
        TEST_ASSERT_EQUAL_UINT32(writable, dut.drive.stage.count);
    }
    TEST_ASSERT_TRUE(writable > 40u);
    send_param_commit(EPAC_COMMIT_OP_COMMIT, writable);
    tick();
    expect_commit(EPAC_COMMIT_OP_COMMIT, EPAC_PSTATUS_OK, writable, EPAC_CONSTRAINT_NONE);
    expect_settings(&before);
}

/* A stage left untouched for EPAC_PARAM_STAGE_TIMEOUT_MS is discarded by
 * the tick (a master gone): a Commit after it finds none (StageExpired);
 * one touched in time lives on. */
void test_stale_stage_expires(void)
{
    begin_stage();
    for (int i = 0; i < 3; i++) {
        ticks((int)EPAC_PARAM_STAGE_TIMEOUT_MS - 100);
        stage(EPAC_PARAM_K, 50.0f + (float)i, EPAC_PSTATUS_OK);   /* touched in time */
    }
    TEST_ASSERT_TRUE(dut.drive.stage.open);
    ticks((int)EPAC_PARAM_STAGE_TIMEOUT_MS + 1);
    TEST_ASSERT_FALSE(dut.drive.stage.open);
    TEST_ASSERT_EQUAL_UINT32(1u, dut.drive.stage.counters.expiries);
    send_param_commit(EPAC_COMMIT_OP_COMMIT, 1u);
    tick();
    expect_commit(EPAC_COMMIT_OP_COMMIT, EPAC_PSTATUS_NO_STAGE, 0u,
                  EPAC_CONSTRAINT_STAGE_EXPIRED);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 100.0f, dut.drive.app.cfg.gains.k_per_s);
    /* a ParamWrite is taken again */
    send_param_write(EPAC_PARAM_K, 60.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OK, last_response().status);
}

/* Defaults: the settings epac_drive_init was given, in force, only while
 * disabled; the store untouched. */
void test_factory_defaults(void)
{
    const epac_settings_t factory = settings_now();
    send_param_write(EPAC_PARAM_K, 60.0f);
    tick();
    send_param_write(EPAC_PARAM_HEARTBEAT_MS, 250.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT32(250u, dut.drive.dcfg.heartbeat_ms);
    enable_and_run();
    send_param_commit(EPAC_COMMIT_OP_DEFAULTS, 0u);
    tick();
    expect_commit(EPAC_COMMIT_OP_DEFAULTS, EPAC_PSTATUS_REFUSED_IN_STATE, 0u,
                  EPAC_CONSTRAINT_NONE);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 60.0f, dut.drive.app.cfg.gains.k_per_s);
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_DISABLE_CHOICE);
    tick();
    const uint32_t writes = fake_hal.store_writes;
    send_param_commit(EPAC_COMMIT_OP_DEFAULTS, 0u);
    tick();
    expect_commit(EPAC_COMMIT_OP_DEFAULTS, EPAC_PSTATUS_OK, 0u, EPAC_CONSTRAINT_NONE);
    expect_settings(&factory);
    TEST_ASSERT_EQUAL_UINT32(writes, fake_hal.store_writes);
    TEST_ASSERT_EQUAL_UINT32(1u, dut.drive.defaults_applied);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_param_read_and_write_at_tick_boundary);
    RUN_TEST(test_param_write_refusals);
    RUN_TEST(test_drive_param_telemetry_rate);
    RUN_TEST(test_regress_param_write_and_enable_in_one_tick);
    RUN_TEST(test_velocity_kind_written_over_can);
    RUN_TEST(test_regress_tiny_telemetry_rate_refused);
    RUN_TEST(test_param_save_and_load_round_trip);
    RUN_TEST(test_param_store_never_written_while_enabled);
    RUN_TEST(test_boot_with_a_corrupt_record_keeps_the_defaults_and_says_so);
    RUN_TEST(test_boot_record_is_all_or_nothing);
    RUN_TEST(test_store_absent_empty_and_failing);
    RUN_TEST(test_drive_setting_write_keeps_the_application);
    RUN_TEST(test_write_that_cannot_be_applied_changes_nothing);
    RUN_TEST(test_init_refuses_a_port_limit_it_cannot_use);
    RUN_TEST(test_negligible_gains_refused);
    RUN_TEST(test_atomic_set_is_all_or_nothing_and_order_proof);
    RUN_TEST(test_stiff_bristles_run_in_the_modes_without_the_observer);
    RUN_TEST(test_stage_interleavings);
    RUN_TEST(test_node_reset_mid_stage);
    RUN_TEST(test_stage_more_than_there_are_parameters);
    RUN_TEST(test_stale_stage_expires);
    RUN_TEST(test_factory_defaults);
    return UNITY_END();
}
