/*
 * drive_fixture.c - the drive tests' fixture (see drive_fixture.h), moved
 * unchanged from tests/test_drive.c.
 */
#include <math.h>
#include <string.h>
#include "unity.h"
#include "drive_fixture.h"

epac_config_f32_t cfg;
epac_drive_config_t dcfg;
epac_node_t dut;

drive_check_t check;
static bool tick_clear_fault;   /* a ClearFault was injected for this tick */
static bool tick_estop;         /* an EmergencyStop was injected for this tick */

void drive_fixture_set_up(epac_mode_t mode)
{
    fake_hal_reset();
    drive_check_init(&check);
    tick_clear_fault = false;
    tick_estop = false;
    epac_config_default_f32(&cfg);
    cfg.mode = mode;
    epac_drive_config_default(&dcfg);
    dcfg.node_id = NODE;
    /* the drive these tests were written for: stops that cut at once and
     * set-points used as they come (tests/test_drive_motion.c covers the
     * defaults' decelerating stops, a_max and the travel limits) */
    dcfg.stop_cat = EPAC_STOP_CAT0;
    dcfg.a_max_m_per_s2 = 0.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&dut, &cfg, &dcfg, NULL));
}

/* A frame for the drive's next tick; ClearFault and EmergencyStop for this
 * node or the broadcast are noted for the latch invariant. */
void inject(const epac_can_frame_t *f)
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

/* One control period: the node ticks, the drive's invariants are checked
 * (tests/support/drive_check.h), then the clock moves by 1 ms. */
void tick(void)
{
    (void)epac_node_tick(&dut);
    const char *broken = drive_check_tick(&check, &dut, tick_clear_fault, tick_estop);
    TEST_ASSERT_TRUE_MESSAGE(broken == NULL, broken ? broken : "");
    tick_clear_fault = false;
    tick_estop = false;
    fake_hal.clock_us += TICK_US;
}

void ticks(int n)
{
    for (int i = 0; i < n; i++) {
        tick();
    }
}

epac_can_frame_t mk(unsigned node, unsigned cmd, uint8_t dlc)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = EPAC_CAN_ID(node, cmd);
    f.dlc = dlc;
    return f;
}

void send_command(unsigned node, uint8_t command)
{
    epac_can_frame_t f = mk(node, EPAC_CMD_COMMAND, 1u);
    struct epac_can_command_t m = {.command = command};
    TEST_ASSERT_EQUAL_INT(1, epac_can_command_pack(f.data, &m, sizeof(f.data)));
    inject(&f);
}

void send_force(float f_n, uint8_t dlc)
{
    epac_can_frame_t fr = drive_check_set_force_frame(NODE, f_n, 0.0f);
    fr.dlc = dlc;
    inject(&fr);
}

void send_setvel(float vd, float vd_dot)
{
    epac_can_frame_t f = mk(NODE, EPAC_CMD_SET_VELOCITY, 8u);
    struct epac_can_set_velocity_t m = {.vd = vd, .vd_dot = vd_dot};
    TEST_ASSERT_EQUAL_INT(8, epac_can_set_velocity_pack(f.data, &m, sizeof(f.data)));
    inject(&f);
}

void send_param_write(uint8_t id, float value)
{
    epac_can_frame_t f = mk(NODE, EPAC_CMD_PARAM_WRITE, 8u);
    struct epac_can_param_write_t m = {.param_id = id, .value = value};
    TEST_ASSERT_EQUAL_INT(8, epac_can_param_write_pack(f.data, &m, sizeof(f.data)));
    inject(&f);
}

/* The last frame sent with cmd id `cmd` (within the fake's ring), or NULL. */
const epac_can_frame_t *last_tx(unsigned cmd)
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

uint32_t count_tx(unsigned cmd)
{
    return fake_hal.can_tx_by_cmd[cmd];
}

struct epac_can_heartbeat_t last_heartbeat(void)
{
    struct epac_can_heartbeat_t hb;
    const epac_can_frame_t *f = last_tx(EPAC_CMD_HEARTBEAT);
    TEST_ASSERT_NOT_NULL(f);
    TEST_ASSERT_EQUAL_INT(0, epac_can_heartbeat_unpack(&hb, f->data, f->dlc));
    return hb;
}

struct epac_can_param_response_t last_response(void)
{
    struct epac_can_param_response_t r;
    const epac_can_frame_t *f = last_tx(EPAC_CMD_PARAM_RESPONSE);
    TEST_ASSERT_NOT_NULL(f);
    TEST_ASSERT_EQUAL_INT(0, epac_can_param_response_unpack(&r, f->data, f->dlc));
    return r;
}

/* How many frames ago (0 = the last one sent) the last frame with cmd id
 * `cmd` went out, or -1. */
static int32_t tx_age(unsigned cmd)
{
    const uint32_t n = fake_hal.can_tx_count;
    const uint32_t kept = (n < FAKE_HAL_CAN_TX_MAX) ? n : FAKE_HAL_CAN_TX_MAX;
    for (uint32_t k = 0; k < kept; k++) {
        const epac_can_frame_t *f = &fake_hal.can_tx[(n - 1u - k) % FAKE_HAL_CAN_TX_MAX];
        if ((f->id & 0x1Fu) == cmd) {
            return (int32_t)k;
        }
    }
    return -1;
}

struct epac_can_param_refusal_t last_refusal(void)
{
    struct epac_can_param_refusal_t r;
    const epac_can_frame_t *f = last_tx(EPAC_CMD_PARAM_REFUSAL);
    TEST_ASSERT_NOT_NULL(f);
    TEST_ASSERT_EQUAL_INT(0, epac_can_param_refusal_unpack(&r, f->data, f->dlc));
    /* it follows the ParamResponse it explains */
    TEST_ASSERT_EQUAL_INT((int)tx_age(EPAC_CMD_PARAM_RESPONSE) - 1, (int)tx_age(EPAC_CMD_PARAM_REFUSAL));
    return r;
}

void expect_refusal(uint8_t param, uint8_t status, uint8_t constraint, float bound)
{
    const struct epac_can_param_refusal_t r = last_refusal();
    TEST_ASSERT_EQUAL_UINT8(param, r.param_id);
    TEST_ASSERT_EQUAL_UINT8(status, r.status);
    TEST_ASSERT_EQUAL_UINT8(constraint, r.constraint);
    TEST_ASSERT_FLOAT_WITHIN(1.0e-6f * fabsf(bound) + 1.0e-12f, bound, r.bound);
}

void send_param_stage(uint8_t id, float value)
{
    epac_can_frame_t f = mk(NODE, EPAC_CMD_PARAM_STAGE, 8u);
    struct epac_can_param_stage_t m = {.param_id = id, .value = value};
    TEST_ASSERT_EQUAL_INT(8, epac_can_param_stage_pack(f.data, &m, sizeof(f.data)));
    inject(&f);
}

void send_param_commit(uint8_t op, uint8_t count)
{
    epac_can_frame_t f = mk(NODE, EPAC_CMD_PARAM_COMMIT, 2u);
    struct epac_can_param_commit_t m = {.op = op, .count = count};
    TEST_ASSERT_EQUAL_INT(2, epac_can_param_commit_pack(f.data, &m, sizeof(f.data)));
    inject(&f);
}

struct epac_can_param_commit_response_t last_commit_response(void)
{
    struct epac_can_param_commit_response_t r;
    const epac_can_frame_t *f = last_tx(EPAC_CMD_PARAM_COMMIT_RESPONSE);
    TEST_ASSERT_NOT_NULL(f);
    TEST_ASSERT_EQUAL_INT(0, epac_can_param_commit_response_unpack(&r, f->data, f->dlc));
    return r;
}

void enable_and_run(void)
{
    send_command(NODE, EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    send_setvel(1.0f, 0.0f);
    tick();
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, dut.drive.state);
}

uint32_t heartbeats_until_next(void)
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

/* Re-init the node with dcfg (after changing a setting of the test's dcfg). */
void reinit(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&dut, &cfg, &dcfg, NULL));
    drive_check_init(&check);
}
