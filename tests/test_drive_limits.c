/*
 * test_drive_limits.c - the CAN drive's limits in simulated time against
 * the fake HAL: overspeed (Fault, 0 N in that tick), set-points beyond
 * v_max refused, a compensator that diverges or was never built (Fault
 * Diverged, 0 N), the heartbeat's Saturated and AdaptFrozen flags at the
 * force limit, and random frames and random traffic at the bus's full rate
 * that never crash the drive nor move it beyond force_max and v_max.  The
 * two random tests share one generator (fuzz_next), in this order.
 *
 * The fixture (setUp's drive, inject/tick and the frame helpers, NODE) is
 * tests/support/drive_fixture.h; the drive's invariants
 * (tests/support/drive_check.h) are checked after every tick.  Frames are
 * built with the generated codec (epac_can.h), the same one the firmware
 * uses; test_codec_conformance.py holds that codec against cantools in
 * Python.  tests/test_drive_limits_robust.c runs this file
 * unchanged in the robust mode.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "unity.h"
#include "epac/epac_drive.h"
#include "epac_can.h"
#include "drive_fixture.h"

void test_random_frames_never_crash_or_drive_unsafely(void);
void test_overspeed_faults_with_zero_force_in_that_tick(void);
void test_overspeed_counter_counts_every_overspeed_fault(void);
void test_set_velocity_beyond_v_max_refused(void);
void test_random_traffic_stays_within_the_limits(void);
void test_divergence_faults_the_drive(void);
void test_heartbeat_flags_follow_saturation_and_freezing(void);
void test_unbuilt_compensator_faults_the_enabled_drive(void);

void setUp(void)
{
    drive_fixture_set_up(EPAC_DRIVE_TEST_MODE);
}

void tearDown(void)
{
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
        TEST_ASSERT_TRUE(dut.drive.state <= EPAC_STATE_FAULT);
        TEST_ASSERT_TRUE(isfinite(fake_hal.last_force_n));
        if (dut.drive.state != EPAC_STATE_OPERATION_ENABLED) {
            TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_force_n);
        }
    }
    const epac_proto_counters_t *c = &dut.proto.counters;
    TEST_ASSERT_EQUAL_UINT32(injected, c->rx_frames);
    TEST_ASSERT_EQUAL_UINT32(c->rx_frames, c->rx_accepted + c->rx_rejected + c->rx_ignored +
                                               c->rx_error_frames);
    TEST_ASSERT_EQUAL_UINT32(c->rx_rejected, c->rej_dlc + c->rej_unknown + c->rej_not_finite +
                                                 c->rej_range + c->rej_state);
    TEST_ASSERT_TRUE(c->rx_rejected > FUZZ_FRAMES / 4u);   /* most random frames are bad */
    TEST_ASSERT_TRUE(c->rx_accepted > 0u);                  /* and some are valid */
}

/* |v| beyond 1.25 v_max: Fault(Overspeed), and that very tick commands 0 N;
 * just below it the drive still drives. */
void test_overspeed_faults_with_zero_force_in_that_tick(void)
{
    cfg.v_max_m_per_s = 20.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&dut, &cfg, &dcfg, NULL));
    fake_hal.velocity_m_per_s = 24.9f;
    enable_and_run();
    TEST_ASSERT_TRUE(fabsf(fake_hal.last_cmd_n) > 1.0f);
    fake_hal.velocity_m_per_s = -25.1f;
    send_setvel(1.0f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_OVERSPEED, dut.drive.fault);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 0.0f, fake_hal.last_cmd_n);
    TEST_ASSERT_EQUAL_UINT32(1u, dut.drive.app.counters.overspeed);
    ticks(100);
    TEST_ASSERT_EQUAL_UINT8(EPAC_FAULT_OVERSPEED, last_heartbeat().fault_code);
}

/* A run that overspeeds, then the tool's
 * parameter write-back, ClearFault, a second run that overspeeds.  The
 * overspeed counter (the SIL summary's "overspeed") counts each Overspeed
 * fault, checked after every tick: by the fixture's invariants (it never
 * goes down, moves only into Fault, and every Overspeed fault moves it)
 * and here against the faults seen: a compensator parameter write rebuilds
 * the application, and its counters must survive the rebuild. */
void test_overspeed_counter_counts_every_overspeed_fault(void)
{
    cfg.v_max_m_per_s = 20.0f;
    reinit();
    uint32_t faults = 0u;
    for (int run = 0; run < 2; run++) {
        fake_hal.velocity_m_per_s = 1.0f;
        enable_and_run();
        bool faulted = false;
        for (int n = 0; n < 50; n++) {
            fake_hal.velocity_m_per_s = (n < 20) ? 1.0f : 26.0f;   /* 26 > 1.25 * 20 */
            send_setvel(1.0f, 0.0f);
            const epac_drive_state_t before = dut.drive.state;
            tick();
            if (before != EPAC_STATE_FAULT && dut.drive.state == EPAC_STATE_FAULT &&
                dut.drive.fault == EPAC_FAULT_OVERSPEED) {
                faults++;
                faulted = true;
            }
            TEST_ASSERT_EQUAL_UINT32(faults, dut.drive.app.counters.overspeed);
        }
        TEST_ASSERT_TRUE(faulted);
        fake_hal.velocity_m_per_s = 0.0f;
        send_command(NODE, EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
        tick();
        TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, dut.drive.state);
        /* the write-back after the run: the compensator is rebuilt */
        send_param_write(EPAC_PARAM_K, 90.0f + (float)run);
        tick();
        TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_OK, last_response().status);
        TEST_ASSERT_EQUAL_UINT32(faults, dut.drive.app.counters.overspeed);
        epac_drive_status_t st;
        epac_node_status(&dut, &st);
        TEST_ASSERT_EQUAL_UINT32(faults, st.app.overspeed);
    }
    TEST_ASSERT_EQUAL_UINT32(2u, faults);
}

/* A SetVelocity beyond v_max (inside the DBC's range) is refused and
 * counted as out of range; it neither changes v_d nor feeds the watchdog. */
void test_set_velocity_beyond_v_max_refused(void)
{
    cfg.v_max_m_per_s = 20.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&dut, &cfg, &dcfg, NULL));
    enable_and_run();
    const uint32_t range = dut.proto.counters.rej_range;
    for (int n = 0; n < 150; n++) {
        send_setvel(20.5f, 0.0f);
        tick();
    }
    TEST_ASSERT_EQUAL_UINT32(range + 150u, dut.proto.counters.rej_range);
    TEST_ASSERT_FLOAT_WITHIN(TOL_VALUE, 1.0f, dut.drive.app.sp.cmd_vd_m_per_s);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_WATCHDOG, dut.drive.fault);
}

/* Random standard-id frames at the bus's full rate
 * (cangen style: random id, DLC and payload; 8 frames per 1 ms tick, about
 * what 1 Mbit/s carries) against the default drive, driving a simple plant
 * (10 kg, 50 N Coulomb friction).  The drive must move only within its
 * limits: |u| <= force_max (500 N), every set-point in use within v_max
 * (2 m/s), and |v| never far past the overspeed trip at 1.25 v_max. */
void test_random_traffic_stays_within_the_limits(void)
{
    epac_config_default_f32(&cfg);   /* the flashed drive's defaults */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&dut, &cfg, &dcfg, NULL));
    const float fmax = dut.drive.app.cfg.force_max_n;
    const float vmax = dut.drive.app.cfg.v_max_m_per_s;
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
        TEST_ASSERT_TRUE(fabsf(dut.drive.app.sp.cmd_vd_m_per_s) <= vmax);
        if (dut.drive.state == EPAC_STATE_OPERATION_ENABLED) {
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
           dut.drive.counters.watchdog_trips, dut.drive.app.counters.overspeed);
    TEST_ASSERT_TRUE(enabled_ticks > 1000u);   /* the traffic did drive it */
    TEST_ASSERT_TRUE(u_peak > 100.0f);
    TEST_ASSERT_TRUE(v_peak <= EPAC_OVERSPEED_FACTOR * vmax + 0.1f);
}

/* A compensator whose estimate blows up (its observer state made
 * non-finite: the paper's observer, or the robust mode's predictor) faults
 * the drive as Diverged, with 0 N in that tick. */
void test_divergence_faults_the_drive(void)
{
    fake_hal.velocity_m_per_s = 0.4f;
    enable_and_run();
    if (dut.drive.app.comp.mode == EPAC_MODE_ROBUST) {
        dut.drive.app.comp.robust.vhat_m_per_s = INFINITY;
    } else {
        dut.drive.app.comp.observer.vhat_m_per_s = INFINITY;
    }
    send_setvel(1.0f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_DIVERGED, dut.drive.fault);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_cmd_n);
}

/* The heartbeat's Saturated and AdaptFrozen flags say whether the force was
 * clipped / α̂ held since the previous heartbeat; after an EmergencyStop
 * there is no force, so no longer saturated. */
void test_heartbeat_flags_follow_saturation_and_freezing(void)
{
    cfg.force_max_n = 150.0f;
    reinit();
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_ENABLE));
    float v = 0.0f;
    uint32_t sat0 = 0u;
    uint32_t frz0 = 0u;
    uint32_t hb = dut.drive.counters.heartbeats;
    int seen_sat = 0;
    int seen_frz = 0;
    int seen_quiet = 0;
    for (int n = 0; n < 4000; n++) {
        const float t = (float)n * 1e-3f;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_set_velocity(&dut.drive, 2.0f * sinf(5.0f * t),
                                                               10.0f * cosf(5.0f * t)));
        fake_hal.velocity_m_per_s = v;
        tick();
        const float f = 100.0f * ((v > 0.0f) ? 1.0f : ((v < 0.0f) ? -1.0f : 0.0f));
        v += 1e-3f * (fake_hal.last_cmd_n - f) / cfg.model.mass_kg;
        if (dut.drive.counters.heartbeats != hb) {
            hb = dut.drive.counters.heartbeats;
            const struct epac_can_heartbeat_t h = last_heartbeat();
            const uint32_t sat = dut.drive.app.comp.counters.saturations;
            const uint32_t frz = epac_compensator_frozen_count(&dut.drive.app.comp);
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
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_QUICK_STOP_ACTIVE, dut.drive.state);
    TEST_ASSERT_EQUAL_UINT8(0u, last_heartbeat().flag_saturated);
    TEST_ASSERT_EQUAL_UINT8(0u, last_heartbeat().flag_adapt_frozen);
}

/* A compensator that was never built (its init failed: magic 0) makes the
 * application's tick answer EPAC_ERR_STATE; an enabled drive treats that as
 * a control it cannot trust and faults (Diverged, 0 N), never runs on at
 * 0 N as if enabled. */
void test_unbuilt_compensator_faults_the_enabled_drive(void)
{
    fake_hal.velocity_m_per_s = 0.5f;
    enable_and_run();
    memset(&dut.drive.app.comp, 0, sizeof(dut.drive.app.comp));   /* as a failed init leaves it */
    send_setvel(0.5f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_DIVERGED, dut.drive.fault);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_cmd_n);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_random_frames_never_crash_or_drive_unsafely);
    RUN_TEST(test_overspeed_faults_with_zero_force_in_that_tick);
    RUN_TEST(test_overspeed_counter_counts_every_overspeed_fault);
    RUN_TEST(test_set_velocity_beyond_v_max_refused);
    RUN_TEST(test_random_traffic_stays_within_the_limits);
    RUN_TEST(test_divergence_faults_the_drive);
    RUN_TEST(test_heartbeat_flags_follow_saturation_and_freezing);
    RUN_TEST(test_unbuilt_compensator_faults_the_enabled_drive);
    return UNITY_END();
}
