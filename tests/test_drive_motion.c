/*
 * test_drive_motion.c - the drive with its shipped defaults on a moving
 * axis: stops of category 1 (Disable, EmergencyStop, the watchdog) that
 * decelerate within the force limit before the force is cut, and of
 * category 0; the set-point in use within v_max and a_max whatever the
 * master sent; an Enable that starts from the measured velocity; the
 * position from encoder counts; the travel limits (the axis brakes to stay
 * inside, faults TravelLimit, refuses set-points that point further out);
 * the board's settings as parameters (refused while enabled, refused by
 * the port, persisted and applied at boot); the force mode's stops (on the
 * PI law) and travel limits.
 *
 * The axis is tests/support/axis_sim.h, fed by the fake HAL's force: a
 * mass of 10 kg (the model's) with 20 N of Coulomb and 2 N s/m of viscous
 * friction; the fake's encoder gives its velocity and its count at 1 um.  The drive's invariants
 * (tests/support/drive_check.h) are checked after every tick.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "unity.h"
#include "epac/epac_drive.h"
#include "epac_can.h"
#include "axis_sim.h"
#include "drive_check.h"
#include "fake_hal.h"

#define TICK_US 1000u
#define NODE 3u
#define RES_M AXIS_SIM_RES_M

void setUp(void);
void tearDown(void);
void test_disable_decelerates_then_cuts(void);
void test_emergency_stop_decelerates_into_quick_stop(void);
void test_watchdog_decelerates_into_its_fault(void);
void test_category_0_cuts_at_once(void);
void test_what_a_stop_refuses_and_what_it_takes(void);
void test_sensor_fault_while_stopping_cuts_at_once(void);
void test_a_lone_set_point_cannot_run_away(void);
void test_enable_starts_from_the_measured_velocity(void);
void test_position_from_counts_across_the_wrap(void);
void test_travel_limit_brakes_inside_then_faults(void);
void test_stop_from_full_speed_stays_inside_the_travel(void);
void test_travel_refusals(void);
void test_random_traffic_never_reaches_the_ends(void);
void test_board_settings_are_parameters(void);
void test_board_settings_persist_and_apply_at_boot(void);
void test_force_mode_disable_brakes_to_standstill(void);
void test_force_mode_category_0_cuts_at_once(void);
void test_force_mode_travel_limit_brakes_inside_then_faults(void);
void test_force_mode_random_traffic_never_reaches_the_ends(void);
void test_force_mode_ramp_is_a_ramp_whatever_the_frames_gaps(void);

static epac_config_f32_t cfg;
static epac_drive_config_t dcfg;
static epac_node_t dut;
static drive_check_t check;
static bool tick_clear;
static bool tick_estop;
static axis_sim_t axis;
static void force_mode(void);
#define x_m (axis.x_m)
#define v_m_per_s (axis.v_m_per_s)

void setUp(void)
{
    fake_hal_reset();
    fake_hal.store_present = true;
    drive_check_init(&check);
    tick_clear = false;
    tick_estop = false;
    axis_sim_init(&axis);
    epac_config_default_f32(&cfg);   /* 500 N, 2 m/s */
    cfg.mode = EPAC_MODE_PI;
    epac_drive_config_default(&dcfg);   /* a_max 20 m/s^2, stop_cat 1, travel off */
    dcfg.node_id = NODE;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&dut, &cfg, &dcfg, NULL));
}

void tearDown(void)
{
}

static void inject(const epac_can_frame_t *f)
{
    const unsigned node = (unsigned)(f->id >> 5);
    if ((f->id & 0x1Fu) == EPAC_CMD_COMMAND && (node == NODE || node == EPAC_NODE_BROADCAST)) {
        tick_clear |= f->data[0] == EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE;
        tick_estop |= f->data[0] == EPAC_CAN_COMMAND_COMMAND_EMERGENCY_STOP_CHOICE;
    }
    fake_hal_can_inject(f);
    check.injected++;
}

static void tick(void)
{
    axis_sim_sense(&axis);
    (void)epac_node_tick(&dut);
    const char *broken = drive_check_tick(&check, &dut, tick_clear, tick_estop);
    TEST_ASSERT_TRUE_MESSAGE(broken == NULL, broken ? broken : "");
    tick_clear = false;
    tick_estop = false;
    axis_sim_move(&axis);
    fake_hal.clock_us += TICK_US;
}

static void send_command(uint8_t command)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = EPAC_CAN_ID(NODE, EPAC_CMD_COMMAND);
    f.dlc = 1u;
    f.data[0] = command;
    inject(&f);
}

static void send_setvel(float vd, float vd_dot)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = EPAC_CAN_ID(NODE, EPAC_CMD_SET_VELOCITY);
    f.dlc = 8u;
    const struct epac_can_set_velocity_t m = {.vd = vd, .vd_dot = vd_dot};
    (void)epac_can_set_velocity_pack(f.data, &m, sizeof(f.data));
    inject(&f);
}

static void send_force(float f_n)
{
    const epac_can_frame_t f = drive_check_set_force_frame(NODE, f_n, 0.0f);
    inject(&f);
}

/* Enable, then push with f for n ticks (the axis: (f - 20 N - 2 v) / 10 kg). */
static void push(float f, int n)
{
    send_command(EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    for (int i = 0; i < n; i++) {
        send_force(f);
        tick();
    }
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
}

/* Enable, then stream v_d = v for n ticks. */
static void cruise(float v, int n)
{
    send_command(EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    for (int i = 0; i < n; i++) {
        send_setvel(v, 0.0f);
        tick();
    }
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    TEST_ASSERT_FLOAT_WITHIN(0.02f, v, (float)v_m_per_s);
}

/* Ticks until the drive leaves STOPPING (at most max); their number. */
static int stop_ticks(int max, double *peak_decel)
{
    int n = 0;
    double v_prev = v_m_per_s;
    *peak_decel = 0.0;
    while (dut.drive.state == EPAC_STATE_STOPPING && n < max) {
        tick();
        const double a = fabs(v_m_per_s - v_prev) / 1.0e-3;
        *peak_decel = fmax(*peak_decel, a);
        v_prev = v_m_per_s;
        n++;
    }
    return n;
}

/* Disable at 1 m/s: STOPPING, the force brakes (it is not cut), the axis
 * decelerates at about a_b = min(a_max 20, 500 N / (2 * 10 kg) = 25) =
 * 20 m/s^2, and the drive is SwitchOnDisabled with 0 N and the stage off
 * once it stands still: after about 1 / 20 s = 50 ms. */
void test_disable_decelerates_then_cuts(void)
{
    cruise(1.0f, 300);
    TEST_ASSERT_FLOAT_WITHIN(1.0e-4f, 20.0f, dut.drive.brake_m_per_s2);
    send_command(EPAC_CAN_COMMAND_COMMAND_DISABLE_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_STOPPING, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, dut.drive.stop_target);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_NONE, dut.drive.fault);
    TEST_ASSERT_TRUE(fake_hal.motor_enabled);
    TEST_ASSERT_TRUE(fake_hal.last_force_n < 0.0f);   /* braking */
    double peak = 0.0;
    const int n = stop_ticks(400, &peak);
    printf("  disable at 1 m/s: %d ticks to stand still, peak deceleration %.1f m/s^2\n", n,
           peak);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, dut.drive.state);
    TEST_ASSERT_TRUE(n >= 40 && n <= 120);
    TEST_ASSERT_TRUE(fabs(v_m_per_s) < 0.01);
    TEST_ASSERT_TRUE(peak < 30.0);                     /* within the force limit */
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_force_n);
    TEST_ASSERT_FALSE(fake_hal.motor_enabled);
    /* the heartbeat told each state */
    TEST_ASSERT_TRUE(fake_hal.can_tx_by_cmd[EPAC_CMD_HEARTBEAT] >= 4u);
}

/* EmergencyStop while running: the same ramp, then QuickStopActive, latched
 * until ClearFault. */
void test_emergency_stop_decelerates_into_quick_stop(void)
{
    cruise(-1.5f, 300);
    send_command(EPAC_CAN_COMMAND_COMMAND_EMERGENCY_STOP_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_STOPPING, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_QUICK_STOP_ACTIVE, dut.drive.stop_target);
    TEST_ASSERT_TRUE(fake_hal.last_force_n > 0.0f);
    double peak = 0.0;
    (void)stop_ticks(400, &peak);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_QUICK_STOP_ACTIVE, dut.drive.state);
    TEST_ASSERT_TRUE(fabs(v_m_per_s) < 0.01);
    for (int i = 0; i < 50; i++) {
        tick();
    }
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_QUICK_STOP_ACTIVE, dut.drive.state);
    send_command(EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, dut.drive.state);
}

/* The master falls silent: after watchdog_ms the drive stops (Watchdog is
 * the cause it reports while it stops), then faults. */
void test_watchdog_decelerates_into_its_fault(void)
{
    cruise(1.0f, 300);
    int n = 0;
    while (dut.drive.state == EPAC_STATE_OPERATION_ENABLED && n < 200) {
        tick();
        n++;
    }
    TEST_ASSERT_EQUAL_INT(100, n);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_STOPPING, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_WATCHDOG, dut.drive.fault);
    double peak = 0.0;
    (void)stop_ticks(400, &peak);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_WATCHDOG, dut.drive.fault);
    TEST_ASSERT_TRUE(fabs(v_m_per_s) < 0.01);
    TEST_ASSERT_EQUAL_UINT32(1u, dut.drive.counters.watchdog_trips);
}

/* stop_cat 0: a Disable cuts at once, the axis coasts (in the velocity
 * modes from a cruise at 1 m/s, in the force mode from a push of 50 N). */
static void category_0_cuts_at_once(bool force)
{
    dcfg.stop_cat = EPAC_STOP_CAT0;
    if (force) {
        force_mode();
        push(50.0f, 300);
    } else {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&dut, &cfg, &dcfg, NULL));
        cruise(1.0f, 300);
    }
    send_command(EPAC_CAN_COMMAND_COMMAND_DISABLE_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, dut.drive.state);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_force_n);
    TEST_ASSERT_TRUE(v_m_per_s > (force ? 0.5 : 0.9));   /* coasting: only friction slows it */
}

void test_category_0_cuts_at_once(void)
{
    category_0_cuts_at_once(false);
}

void test_force_mode_category_0_cuts_at_once(void)
{
    category_0_cuts_at_once(true);
}

/* During a stop: Enable, ClearFault and SetVelocity are refused in state
 * (the stop is not undone by a late frame); a Disable is fine; an
 * EmergencyStop makes QuickStop its target. */
void test_what_a_stop_refuses_and_what_it_takes(void)
{
    cruise(1.0f, 300);
    send_command(EPAC_CAN_COMMAND_COMMAND_DISABLE_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_STOPPING, dut.drive.state);
    const uint32_t rej = dut.proto.counters.rej_state;
    send_setvel(1.0f, 0.0f);
    send_command(EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    send_command(EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    send_command(EPAC_CAN_COMMAND_COMMAND_DISABLE_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_UINT32(rej + 3u, dut.proto.counters.rej_state);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_STOPPING, dut.drive.state);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 1.0f, dut.drive.app.sp.cmd_vd_m_per_s);   /* unchanged */
    send_command(EPAC_CAN_COMMAND_COMMAND_EMERGENCY_STOP_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_QUICK_STOP_ACTIVE, dut.drive.stop_target);
    double peak = 0.0;
    (void)stop_ticks(400, &peak);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_QUICK_STOP_ACTIVE, dut.drive.state);
}

/* A control it cannot trust (the encoder fails for 5 periods) cuts the
 * force at once, also during a stop. */
void test_sensor_fault_while_stopping_cuts_at_once(void)
{
    cruise(1.0f, 300);
    send_command(EPAC_CAN_COMMAND_COMMAND_DISABLE_CHOICE);
    tick();
    fake_hal.encoder_status = EPAC_ERR_SENSOR;
    for (int i = 0; i < (int)EPAC_SENSOR_FAULT_TICKS; i++) {
        tick();
    }
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_SENSOR, dut.drive.fault);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_force_n);
    TEST_ASSERT_FALSE(fake_hal.motor_enabled);
}

/* One SetVelocity inside every range (1 m/s, 100 m/s^2) and then silence:
 * the hold would extrapolate to 1 + 100 * 0.1 = 11 m/s; the set-point in
 * use never leaves v_max (2 m/s) nor a_max, the axis never reaches the
 * overspeed threshold, and the watchdog stops it.  With the watchdog off,
 * the set-point ends held at 2 m/s, not beyond. */
void test_a_lone_set_point_cannot_run_away(void)
{
    for (int wd = 0; wd < 2; wd++) {
        if (wd == 1) {
            dcfg.watchdog_ms = 0u;
            TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&dut, &cfg, &dcfg, NULL));
            drive_check_init(&check);
            fake_hal.can_tx_count = 0u;   /* the new drive's transmit count starts again */
            x_m = 0.0;
            v_m_per_s = 0.0;
        }
        send_command(EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
        send_setvel(1.0f, 100.0f);
        double v_peak = 0.0;
        float vd_peak = 0.0f;
        for (int i = 0; i < 600; i++) {
            tick();
            v_peak = fmax(v_peak, fabs(v_m_per_s));
            vd_peak = fmaxf(vd_peak, fabsf(dut.drive.app.vd_used_m_per_s));
            TEST_ASSERT_TRUE(fabsf(dut.drive.app.vd_dot_used_m_per_s2) <= 20.0f * 1.0001f ||
                             dut.drive.state == EPAC_STATE_STOPPING);
        }
        printf("  lone set-point, watchdog %s: peak |v| %.3f m/s, |v_d in use| %.3f m/s\n",
               wd ? "off" : "on", v_peak, (double)vd_peak);
        TEST_ASSERT_TRUE(vd_peak <= 2.0f);
        TEST_ASSERT_TRUE(v_peak < 1.25 * 2.0);
        TEST_ASSERT_EQUAL_UINT32(0u, dut.drive.app.counters.overspeed);
        if (wd == 0) {
            TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
            TEST_ASSERT_EQUAL_INT(EPAC_FAULT_WATCHDOG, dut.drive.fault);
        } else {
            TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
            TEST_ASSERT_FLOAT_WITHIN(1.0e-6f, 2.0f, dut.drive.app.vd_used_m_per_s);
            TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, dut.drive.app.vd_dot_used_m_per_s2);
        }
    }
}

/* After a fault and ClearFault, with the axis still coasting and a stale
 * target of 1.5 m/s from before, an Enable takes up the measured velocity:
 * no jump of the set-point, no full-force chase of the old target. */
void test_enable_starts_from_the_measured_velocity(void)
{
    cruise(1.5f, 300);
    send_command(EPAC_CAN_COMMAND_COMMAND_EMERGENCY_STOP_CHOICE);
    tick();
    dcfg.stop_cat = EPAC_STOP_CAT0;   /* cut at once: the axis coasts on */
    (void)stop_ticks(400, &(double){0.0});
    send_command(EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    tick();
    v_m_per_s = 0.7;                   /* pushed by hand meanwhile */
    tick();
    send_command(EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    TEST_ASSERT_FLOAT_WITHIN(0.05f, 0.7f, dut.drive.app.vd_used_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, dut.drive.app.vd_dot_used_m_per_s2);
    TEST_ASSERT_TRUE(fabsf(fake_hal.last_force_n) < 100.0f);
}

/* The position is the count times the resolution, extended past 32 bits:
 * a counter that wraps through 2^31 and 2^32 keeps it continuous; a
 * parameter write does not lose it. */
void test_position_from_counts_across_the_wrap(void)
{
    fake_hal.count = 0x7FFFFFF0;   /* the counter as it is: no axis model here */
    (void)epac_node_tick(&dut);
    TEST_ASSERT_TRUE(dut.drive.app.pos_valid);
    const int64_t p0 = dut.drive.app.pos_counts;
    TEST_ASSERT_EQUAL_UINT64((uint64_t)0x7FFFFFF0, (uint64_t)p0);
    for (int i = 0; i < 40; i++) {
        fake_hal.count = (int32_t)((uint32_t)fake_hal.count + 1u);
        (void)epac_node_tick(&dut);
    }
    TEST_ASSERT_EQUAL_UINT64((uint64_t)(p0 + 40), (uint64_t)dut.drive.app.pos_counts);
    fake_hal.count = (int32_t)0xFFFFFFF0u;
    (void)epac_node_tick(&dut);
    for (int i = 0; i < 40; i++) {
        fake_hal.count = (int32_t)((uint32_t)fake_hal.count + 1u);
        (void)epac_node_tick(&dut);
    }
    TEST_ASSERT_EQUAL_UINT64((uint64_t)(p0 + 40 + (int64_t)(0xFFFFFFF0u - 0x80000018u) + 40),
                             (uint64_t)dut.drive.app.pos_counts);
    const int64_t before = dut.drive.app.pos_counts;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_write(&dut.drive, EPAC_PARAM_K, 80.0f, NULL));
    TEST_ASSERT_EQUAL_UINT64((uint64_t)before, (uint64_t)dut.drive.app.pos_counts);
    epac_drive_status_t st;
    epac_node_status(&dut, &st);
    TEST_ASSERT_TRUE(st.pos_valid);
    TEST_ASSERT_FLOAT_WITHIN(1.0f, (float)((double)before * RES_M), st.pos_m);
    /* a port without counts: no position */
    fake_hal.count_status = EPAC_ERR_UNSUPPORTED;
    (void)epac_node_tick(&dut);
    TEST_ASSERT_FALSE(dut.drive.app.pos_valid);
}

/* Limits [-0.05, 0.2] m, cruising toward pos_max at 1 m/s: the drive brakes
 * in time (the braking distance 1 / (2 * 20) = 25 mm and the loop's lag),
 * the axis stands still inside the travel, the drive faults TravelLimit;
 * TelemetryD flags the braking. */
void test_travel_limit_brakes_inside_then_faults(void)
{
    dcfg.pos_min_m = -0.05f;
    dcfg.pos_max_m = 0.2f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&dut, &cfg, &dcfg, NULL));
    tick();   /* the first count: the position is known */
    send_command(EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    send_setvel(1.0f, 0.0f);
    tick();
    double x_peak = 0.0;
    int n = 0;
    bool braked_flag = false;
    while (dut.drive.state == EPAC_STATE_OPERATION_ENABLED && n < 2000) {
        send_setvel(1.0f, 0.0f);
        tick();
        n++;
    }
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_STOPPING, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_TRAVEL_LIMIT, dut.drive.fault);
    const double x_trigger = x_m;
    epac_drive_sample_t s;
    epac_drive_sample(&dut.drive, &s);
    braked_flag = s.travel_brake;
    for (int i = 0; i < 500 && dut.drive.state == EPAC_STATE_STOPPING; i++) {
        send_setvel(1.0f, 0.0f);   /* refused: the stop goes on */
        tick();
        x_peak = fmax(x_peak, x_m);
    }
    printf("  travel limit at 0.2 m from 1 m/s: braking began at %.4f m, stopped at %.4f m\n",
           x_trigger, x_peak);
    TEST_ASSERT_TRUE(braked_flag);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_TRAVEL_LIMIT, dut.drive.fault);
    TEST_ASSERT_TRUE(x_peak < 0.2);
    TEST_ASSERT_TRUE(x_peak > 0.15);   /* it did not stop early for nothing */
    TEST_ASSERT_EQUAL_UINT32(1u, dut.drive.counters.travel_stops);
}

/* From v_max (2 m/s) toward a limit: still inside. */
void test_stop_from_full_speed_stays_inside_the_travel(void)
{
    dcfg.pos_min_m = -0.5f;
    dcfg.pos_max_m = 0.5f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&dut, &cfg, &dcfg, NULL));
    tick();
    send_command(EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    double x_lo = 0.0;
    for (int i = 0; i < 3000 && dut.drive.state != EPAC_STATE_FAULT; i++) {
        if (dut.drive.state == EPAC_STATE_OPERATION_ENABLED) {
            send_setvel(-2.0f, 0.0f);
        }
        tick();
        x_lo = fmin(x_lo, x_m);
    }
    printf("  from 2 m/s toward -0.5 m: stopped at %.4f m\n", x_lo);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_TRAVEL_LIMIT, dut.drive.fault);
    TEST_ASSERT_TRUE(x_lo > -0.5);
}

/* After a travel fault: ClearFault and Enable; a set-point further out is
 * refused (OutOfRange), one back inward is taken.  Without a position
 * (no counts) Enable is refused while limits are set.  With no deceleration
 * to brake at (a_max 0, force_max 0) limits are refused by validation. */
void test_travel_refusals(void)
{
    dcfg.pos_min_m = -0.05f;
    dcfg.pos_max_m = 0.1f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&dut, &cfg, &dcfg, NULL));
    tick();
    send_command(EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    for (int i = 0; i < 3000 && dut.drive.state != EPAC_STATE_FAULT; i++) {
        if (dut.drive.state == EPAC_STATE_OPERATION_ENABLED) {
            send_setvel(0.5f, 0.0f);
        }
        tick();
    }
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_TRAVEL_LIMIT, dut.drive.fault);
    send_command(EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    tick();
    send_command(EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_drive_set_velocity(&dut.drive, 0.5f, 0.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_set_velocity(&dut.drive, -0.5f, 0.0f));
    for (int i = 0; i < 100; i++) {
        send_setvel(-0.5f, 0.0f);
        tick();
    }
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    TEST_ASSERT_TRUE(v_m_per_s < -0.3);
    /* no position: Enable refused while the limits are set */
    send_command(EPAC_CAN_COMMAND_COMMAND_DISABLE_CHOICE);
    double peak = 0.0;
    tick();
    (void)stop_ticks(400, &peak);
    fake_hal.count_status = EPAC_ERR_UNSUPPORTED;
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE, epac_drive_command(&dut.drive, EPAC_DRIVE_CMD_ENABLE));
    /* no deceleration to brake at */
    epac_settings_t s = {.comp = cfg, .drive = dcfg};
    s.comp.force_max_n = 0.0f;
    s.drive.a_max_m_per_s2 = 0.0f;
    s.drive.stop_cat = EPAC_STOP_CAT0;
    epac_param_id_t bad = EPAC_PARAM_NONE;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_settings_validate(&s, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_POS_MAX, bad);
    s.drive.pos_max_m = s.drive.pos_min_m;   /* limits off */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_settings_validate(&s, &bad));
    s.drive.stop_cat = EPAC_STOP_CAT1;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_settings_validate(&s, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_STOP_CAT, bad);
}

/* 20 000 random frames of every kind against limits [-0.1, 0.1] m (ends
 * of the travel 2 mm beyond them), in the mode the drive was built with:
 * set-points up to +-2 m/s and +-100 m/s^2, or in the force mode forces up
 * to +-600 N (beyond the 500 N limit); whatever the frames, the axis never
 * reaches an end. */
static void random_traffic_never_reaches_the_ends(bool force)
{
    dcfg.pos_min_m = -0.1f;
    dcfg.pos_max_m = 0.1f;
    dcfg.watchdog_ms = 50u;
    cfg.mode = force ? EPAC_MODE_FORCE : EPAC_MODE_PI;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&dut, &cfg, &dcfg, NULL));
    uint32_t rng = 12345u;
    double x_lo = 0.0;
    double x_hi = 0.0;
    uint32_t stops = 0u;
    float vd = 0.0f;
    float ad = 0.0f;
    for (int i = 0; i < 20000; i++) {
        rng = rng * 1664525u + 1013904223u;
        const uint32_t r = rng >> 8;
        if (r % 150u == 0u) {   /* a new target now and then */
            vd = ((float)((r >> 3) % 4001u) - 2000.0f) * (force ? 0.3f : 1.0e-3f);
            ad = ((float)((r >> 14) % 201u) - 100.0f);
        }
        switch (r % 16u) {
        case 0:   /* a command: Enable most of the time */
            send_command((uint8_t)(((r >> 4) % 4u == 0u) ? 1u + (r >> 6) % 4u : 1u));
            break;
        case 1:
            break;   /* a frame lost: the hold and the watchdog */
        default:
            if (force) {
                send_force(vd);
            } else {
                send_setvel(vd, ad);
            }
            break;
        }
        if (dut.drive.state == EPAC_STATE_FAULT || dut.drive.state == EPAC_STATE_QUICK_STOP_ACTIVE) {
            if ((r & 0x3Fu) == 0u) {
                send_command(EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
            }
        }
        tick();
        x_lo = fmin(x_lo, x_m);
        x_hi = fmax(x_hi, x_m);
        if (dut.drive.fault == EPAC_FAULT_TRAVEL_LIMIT && dut.drive.state == EPAC_STATE_STOPPING) {
            stops++;
        }
        TEST_ASSERT_TRUE_MESSAGE(x_m > -0.102 && x_m < 0.102, "the axis reached an end");
    }
    printf("  random traffic%s: x in [%.4f, %.4f] m, %u ticks braking at a limit, %u travel "
           "stops\n", force ? " (force mode)" : "", x_lo, x_hi, stops,
           dut.drive.counters.travel_stops);
    TEST_ASSERT_TRUE(dut.drive.counters.travel_stops > 0u);   /* the limits were tried */
}

void test_random_traffic_never_reaches_the_ends(void)
{
    random_traffic_never_reaches_the_ends(false);
}

/* The board settings are parameters: written while disabled they reach
 * the port; refused while enabled (state); a value the port cannot use is
 * refused and changes nothing; out of range is refused by the table. */
void test_board_settings_are_parameters(void)
{
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.board_calls);   /* at init */
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 1.0e-6f, fake_hal.board.enc_res_m);
    TEST_ASSERT_EQUAL_INT(EPAC_OK,
                          epac_drive_param_write(&dut.drive, EPAC_PARAM_ENC_RES, 2.0e-6f, NULL));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 2.0e-6f, fake_hal.board.enc_res_m);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 2.0e-6f, dut.drive.app.enc_res_m);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_write(&dut.drive, EPAC_PARAM_ENC_DIR, -1.0f, NULL));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, -1.0f, fake_hal.board.enc_dir);
    TEST_ASSERT_EQUAL_INT(EPAC_OK,
                          epac_drive_param_write(&dut.drive, EPAC_PARAM_AMP_N_PER_V, 600.0f, NULL));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_write(&dut.drive, EPAC_PARAM_ENABLE_ACTIVE_HIGH,
                                                          0.0f, NULL));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.board.enable_active_high);
    /* the port refuses: nothing changes */
    const uint32_t writes = dut.drive.counters.param_writes;
    fake_hal.board_status = EPAC_ERR_RANGE;
    fake_hal.board_bad = EPAC_PARAM_AMP_OFFSET_V;
    epac_param_id_t bad = EPAC_PARAM_NONE;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE,
                          epac_drive_param_write(&dut.drive, EPAC_PARAM_AMP_OFFSET_V, 3.3f, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_AMP_OFFSET_V, bad);
    float v = 0.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_read(&dut.drive, EPAC_PARAM_AMP_OFFSET_V, &v));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 1.65f, v);
    TEST_ASSERT_EQUAL_UINT32(writes, dut.drive.counters.param_writes);
    fake_hal.board_status = EPAC_OK;
    /* out of the table's range, and while enabled */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE,
                          epac_drive_param_write(&dut.drive, EPAC_PARAM_ENC_DIR, 0.0f, NULL));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_POSITIVE,
                          epac_drive_param_write(&dut.drive, EPAC_PARAM_ENC_RES, 0.0f, NULL));
    send_command(EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    send_setvel(0.0f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    const uint32_t calls = fake_hal.board_calls;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE,
                          epac_drive_param_write(&dut.drive, EPAC_PARAM_ENC_RES, 5.0e-6f, NULL));
    TEST_ASSERT_EQUAL_UINT32(calls, fake_hal.board_calls);
    TEST_ASSERT_FALSE(fake_hal.board_while_enabled);
}

/* ParamSave stores them, a new drive's init applies them to the port; a
 * stored board setting the port refuses leaves the defaults (Invalid). */
void test_board_settings_persist_and_apply_at_boot(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK,
                          epac_drive_param_write(&dut.drive, EPAC_PARAM_AMP_N_PER_V, 800.0f, NULL));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_write(&dut.drive, EPAC_PARAM_ENC_DIR, -1.0f, NULL));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_save(&dut.drive, NULL));
    fake_hal.board = (epac_board_config_t){0};
    epac_drive_t again;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_init(&again, &cfg, &dcfg, NULL));
    TEST_ASSERT_EQUAL_INT(EPAC_STORE_OK, again.store_boot.result);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 800.0f, fake_hal.board.amp_n_per_v);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, -1.0f, fake_hal.board.enc_dir);
    float v = 0.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_read(&again, EPAC_PARAM_AMP_N_PER_V, &v));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 800.0f, v);
    /* the port refuses the stored ones: the defaults stay, reported */
    fake_hal.board_status = EPAC_ERR_RANGE;
    epac_drive_t refused;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_drive_init(&refused, &cfg, &dcfg, NULL));
    fake_hal.board_status = EPAC_OK;
}

/* ---- the force mode ---------------------------------------------------------- */

/* The drive (the defaults: stops of category 1) rebuilt in the force mode,
 * its first count read. */
static void force_mode(void)
{
    cfg.mode = EPAC_MODE_FORCE;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&dut, &cfg, &dcfg, NULL));
    tick();
}

/* A force ramp over the bus, 0 to 30 N at 100 N/s, asked for by a master
 * whose frames (each the same: 30 N at 100 N/s) come 1 to 40 ticks apart:
 * the drive runs the ramp at its own ticks, the force applied is the
 * ramp's at every tick and the drive's sample reports it; then 0 N at
 * once (a rate of 0).  Streamed frame by frame instead, the force would
 * step at each late frame, up to 4 N here. */
void test_force_mode_ramp_is_a_ramp_whatever_the_frames_gaps(void)
{
    force_mode();
    send_command(EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    const epac_can_frame_t zero = drive_check_set_force_frame(NODE, 0.0f, 0.0f);
    inject(&zero);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    static const int gaps[] = {1, 3, 7, 12, 25, 40, 2, 9, 31, 5, 17, 40, 1, 1, 22};
    const float rate = 100.0f;
    const double dt = (double)TICK_US * 1e-6;
    const epac_can_frame_t ramp = drive_check_set_force_frame(NODE, 30.0f, rate);
    int next = 0;
    size_t g = 0;
    double worst = 0.0;
    for (int k = 1; k <= 400; k++) {
        if (k - 1 == next) {
            inject(&ramp);
            next += gaps[g++ % (sizeof(gaps) / sizeof(gaps[0]))];
        }
        tick();
        const double want = fmin((double)rate * (double)k * dt, 30.0);
        TEST_ASSERT_FLOAT_WITHIN(1e-3f, (float)want, fake_hal.last_force_n);
        epac_drive_sample_t smp;
        epac_drive_sample(&dut.drive, &smp);
        TEST_ASSERT_FLOAT_WITHIN(0.0f, fake_hal.last_force_n, smp.u_n);
        worst = fmax(worst, fabs((double)fake_hal.last_force_n - want));
    }
    printf("  force ramp over frames 1-40 ticks apart: worst error %.2g N\n", worst);
    inject(&zero);
    tick();
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_force_n);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    TEST_ASSERT_EQUAL_UINT32(0u, dut.proto.counters.rx_rejected);
}

/* Disable in the force mode (category 1): the force set-point no longer
 * drives; the PI law tracks a ramp from the measured velocity to 0 within
 * the force limit, TelemetryA's Vd is that ramp's, and the force is cut
 * once the axis stands still.  A SetForce meanwhile is refused (state). */
void test_force_mode_disable_brakes_to_standstill(void)
{
    force_mode();
    push(50.0f, 300);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 50.0f, fake_hal.last_force_n);
    const double v0 = v_m_per_s;
    TEST_ASSERT_TRUE(v0 > 0.5);
    epac_drive_sample_t s;
    epac_drive_sample(&dut.drive, &s);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, s.vd_m_per_s);
    send_command(EPAC_CAN_COMMAND_COMMAND_DISABLE_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_STOPPING, dut.drive.state);
    TEST_ASSERT_TRUE(fake_hal.last_force_n < 0.0f);   /* braking */
    epac_drive_sample(&dut.drive, &s);
    TEST_ASSERT_TRUE(s.vd_m_per_s > 0.3f && s.vd_m_per_s < (float)v0);
    TEST_ASSERT_TRUE(s.setpoint_limited);
    const uint32_t rej = dut.proto.counters.rej_state;
    send_force(50.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT32(rej + 1u, dut.proto.counters.rej_state);
    double peak = 0.0;
    const int n = stop_ticks(400, &peak);
    printf("  force mode, disable at %.2f m/s: %d ticks to stand still, peak deceleration "
           "%.1f m/s^2\n", v0, n, peak);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, dut.drive.state);
    TEST_ASSERT_TRUE(fabs(v_m_per_s) < 0.01);
    TEST_ASSERT_TRUE(peak < 30.0);   /* within the force limit */
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_force_n);
    TEST_ASSERT_FALSE(fake_hal.motor_enabled);
}

/* A force that pushes toward a travel limit: the drive takes over in time
 * (its check counts what the force adds), brakes to standstill inside the
 * travel and faults TravelLimit.  At the limit a SetForce that pushes
 * further out is refused (OutOfRange), one back inward taken. */
void test_force_mode_travel_limit_brakes_inside_then_faults(void)
{
    dcfg.pos_min_m = -0.05f;
    dcfg.pos_max_m = 0.2f;
    force_mode();
    send_command(EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    tick();
    int n = 0;
    while (dut.drive.state == EPAC_STATE_OPERATION_ENABLED && n < 2000) {
        send_force(300.0f);
        tick();
        n++;
    }
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_STOPPING, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_TRAVEL_LIMIT, dut.drive.fault);
    const double x_trigger = x_m;
    const double v_trigger = v_m_per_s;
    epac_drive_sample_t s;
    epac_drive_sample(&dut.drive, &s);
    TEST_ASSERT_TRUE(s.travel_brake);
    double x_peak = x_m;
    const uint32_t rej = dut.proto.counters.rej_state;
    int braking = 0;
    for (; braking < 500 && dut.drive.state == EPAC_STATE_STOPPING; braking++) {
        send_force(300.0f);   /* refused: the stop goes on */
        tick();
        x_peak = fmax(x_peak, x_m);
    }
    printf("  force mode, 300 N toward 0.2 m: braking began at %.4f m, %.2f m/s, stopped at "
           "%.4f m\n", x_trigger, v_trigger, x_peak);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_FAULT, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_FAULT_TRAVEL_LIMIT, dut.drive.fault);
    TEST_ASSERT_EQUAL_UINT32(rej + (uint32_t)braking, dut.proto.counters.rej_state);
    TEST_ASSERT_TRUE(x_peak < 0.2);
    TEST_ASSERT_TRUE(x_peak > 0.15);
    TEST_ASSERT_TRUE(fabs(v_m_per_s) < 0.01);
    TEST_ASSERT_EQUAL_UINT32(1u, dut.drive.counters.travel_stops);
    /* with room ahead a push out is taken (the check brakes it in time):
     * at the limit itself, 0.5 mm ahead, it is refused; inward is taken */
    send_command(EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STATE, epac_drive_set_force(&dut.drive, 300.0f, 0.0f));   /* disabled */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_write(&dut.drive, EPAC_PARAM_POS_MAX,
                                                          (float)x_m + 5.0e-4f, NULL));
    send_command(EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_drive_set_force(&dut.drive, 300.0f, 0.0f));
    const uint32_t range = dut.proto.counters.rej_range;
    send_force(300.0f);
    tick();
    TEST_ASSERT_EQUAL_UINT32(range + 1u, dut.proto.counters.rej_range);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, fake_hal.last_force_n);
    for (int i = 0; i < 100; i++) {
        send_force(-60.0f);
        tick();
    }
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, -60.0f, fake_hal.last_force_n);
    TEST_ASSERT_TRUE(v_m_per_s < -0.2);
}

void test_force_mode_random_traffic_never_reaches_the_ends(void)
{
    random_traffic_never_reaches_the_ends(true);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_disable_decelerates_then_cuts);
    RUN_TEST(test_emergency_stop_decelerates_into_quick_stop);
    RUN_TEST(test_watchdog_decelerates_into_its_fault);
    RUN_TEST(test_category_0_cuts_at_once);
    RUN_TEST(test_what_a_stop_refuses_and_what_it_takes);
    RUN_TEST(test_sensor_fault_while_stopping_cuts_at_once);
    RUN_TEST(test_a_lone_set_point_cannot_run_away);
    RUN_TEST(test_enable_starts_from_the_measured_velocity);
    RUN_TEST(test_position_from_counts_across_the_wrap);
    RUN_TEST(test_travel_limit_brakes_inside_then_faults);
    RUN_TEST(test_stop_from_full_speed_stays_inside_the_travel);
    RUN_TEST(test_travel_refusals);
    RUN_TEST(test_random_traffic_never_reaches_the_ends);
    RUN_TEST(test_board_settings_are_parameters);
    RUN_TEST(test_board_settings_persist_and_apply_at_boot);
    RUN_TEST(test_force_mode_disable_brakes_to_standstill);
    RUN_TEST(test_force_mode_category_0_cuts_at_once);
    RUN_TEST(test_force_mode_travel_limit_brakes_inside_then_faults);
    RUN_TEST(test_force_mode_random_traffic_never_reaches_the_ends);
    RUN_TEST(test_force_mode_ramp_is_a_ramp_whatever_the_frames_gaps);
    return UNITY_END();
}
