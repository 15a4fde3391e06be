/*
 * test_node.c - the node (firmware/src/epac_node.c): the drive, its protocol
 * and its transmit queue wired into the port's two calls, against the fake
 * HAL.  Init starts all three and queues the boot store report; a tick
 * hands the received frames to the protocol before the drive ticks, turns
 * the drive's events into frames through the protocol, flushes the queue
 * and returns the drive tick's status (the same frames, tick by tick, as
 * the three called by hand in that order); the snapshot is the drive's with
 * the link's counters.  What the frames mean is tests/test_protocol.c's,
 * what the drive does tests/test_drive*.c's.
 */
#include <math.h>
#include <string.h>
#include "unity.h"
#include "drive_check.h"
#include "expect_assert.h"
#include "epac/epac_node.h"
#include "epac_can.h"
#include "fake_hal.h"
#include "status_fields_table.h"

#define NODE 9u
#define TICK_US 1000u
#define RUN_TICKS 600u
#define NODE_C "firmware/src/epac_node.c"

void setUp(void);
void tearDown(void);
void test_programmer_bugs_assert(void);
void test_init_refused_is_the_drive_status_and_queues_nothing(void);
void test_init_reports_the_boot_load_first(void);
void test_init_without_a_store_reports_nothing(void);
void test_tick_hands_frames_to_the_protocol_before_the_drive(void);
void test_tick_is_the_three_called_in_order(void);
void test_tick_returns_the_drive_tick_status(void);
void test_status_is_the_drive_status_with_the_link_counters(void);
void test_drive_status_writes_its_fields_and_zeroes_the_link(void);

static epac_config_f32_t cfg;
static epac_drive_config_t dcfg;
static epac_node_t node;
static drive_check_t check;

void setUp(void)
{
    fake_hal_reset();
    epac_config_default_f32(&cfg);
    epac_drive_config_default(&dcfg);
    dcfg.node_id = NODE;
    drive_check_init(&check);
}

void tearDown(void)
{
}

static epac_can_frame_t frame(unsigned cmd, uint8_t dlc)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = EPAC_CAN_ID(NODE, cmd);
    f.dlc = dlc;
    return f;
}

static void inject(const epac_can_frame_t *f)
{
    fake_hal_can_inject(f);
    check.injected++;
}

static void inject_command(uint8_t command)
{
    epac_can_frame_t f = frame(EPAC_CMD_COMMAND, 1u);
    f.data[0] = command;
    inject(&f);
}

static void inject_setvel(float vd, float vd_dot)
{
    epac_can_frame_t f = frame(EPAC_CMD_SET_VELOCITY, 8u);
    const struct epac_can_set_velocity_t m = {.vd = vd, .vd_dot = vd_dot};
    TEST_ASSERT_EQUAL_INT(8, epac_can_set_velocity_pack(f.data, &m, sizeof(f.data)));
    inject(&f);
}

/* The n-th frame sent since the fake's reset (within its ring). */
static const epac_can_frame_t *tx(uint32_t n)
{
    TEST_ASSERT_TRUE(n < fake_hal.can_tx_count && n < FAKE_HAL_CAN_TX_MAX);
    return &fake_hal.can_tx[n];
}

void test_programmer_bugs_assert(void)
{
    epac_drive_status_t st;
    EXPECT_EPAC_ASSERT(NODE_C, (void)epac_node_init(NULL, &cfg, &dcfg, NULL));
    EXPECT_EPAC_ASSERT(NODE_C, (void)epac_node_tick(NULL));
    EXPECT_EPAC_ASSERT(NODE_C, epac_node_status(NULL, &st));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&node, &cfg, &dcfg, NULL));
    EXPECT_EPAC_ASSERT(NODE_C, epac_node_status(&node, NULL));
}

/* Settings the drive refuses: its status and the field, and no frame. */
void test_init_refused_is_the_drive_status_and_queues_nothing(void)
{
    fake_hal.store_present = true;   /* a store would otherwise be reported */
    dcfg.node_id = EPAC_NODE_BROADCAST;
    epac_param_id_t bad = EPAC_PARAM_NONE;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_node_init(&node, &cfg, &dcfg, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_NODE_ID, bad);
    TEST_ASSERT_EQUAL_UINT32(0u, node.txq.pushed);
    TEST_ASSERT_EQUAL_UINT32(0u, node.proto.hb_flags);
}

/* With a store, what the load at init found goes out as a ParamStoreResponse
 * (Op Boot) in the first tick, after that tick's heartbeat and before the
 * answers of that tick; a store with nothing in it raises ParamRefused in
 * that heartbeat. */
void test_init_reports_the_boot_load_first(void)
{
    fake_hal.store_present = true;   /* and empty */
    dcfg.telemetry_hz = 0.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&node, &cfg, &dcfg, NULL));
    TEST_ASSERT_EQUAL_UINT32(1u, epac_txq_pending(&node.txq, EPAC_TXQ_HIGH));
    TEST_ASSERT_EQUAL_UINT32(0u, fake_hal.can_tx_count);   /* nothing sent before a tick */
    epac_can_frame_t rd = frame(EPAC_CMD_PARAM_READ, 1u);
    rd.data[0] = (uint8_t)EPAC_PARAM_K;
    inject(&rd);
    (void)epac_node_tick(&node);
    TEST_ASSERT_EQUAL_UINT32(3u, fake_hal.can_tx_count);
    TEST_ASSERT_EQUAL_UINT32(EPAC_CAN_ID(NODE, EPAC_CMD_HEARTBEAT), tx(0u)->id);
    TEST_ASSERT_EQUAL_UINT32(EPAC_CAN_ID(NODE, EPAC_CMD_PARAM_STORE_RESPONSE), tx(1u)->id);
    TEST_ASSERT_EQUAL_UINT32(EPAC_CAN_ID(NODE, EPAC_CMD_PARAM_RESPONSE), tx(2u)->id);
    struct epac_can_param_store_response_t r;
    TEST_ASSERT_EQUAL_INT(0, epac_can_param_store_response_unpack(&r, tx(1u)->data, tx(1u)->dlc));
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_OP_BOOT, r.op);
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_EMPTY, r.status);
    struct epac_can_heartbeat_t hb;
    TEST_ASSERT_EQUAL_INT(0, epac_can_heartbeat_unpack(&hb, tx(0u)->data, tx(0u)->dlc));
    TEST_ASSERT_EQUAL_UINT8(1u, hb.flag_param_refused);
}

/* Without a store there is nothing to report: the first tick sends the
 * heartbeat alone. */
void test_init_without_a_store_reports_nothing(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&node, &cfg, &dcfg, NULL));
    TEST_ASSERT_EQUAL_UINT32(0u, node.txq.pushed);
    dcfg.telemetry_hz = 0.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&node, &cfg, &dcfg, NULL));
    (void)epac_node_tick(&node);
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.can_tx_count);
    TEST_ASSERT_EQUAL_UINT32(EPAC_CAN_ID(NODE, EPAC_CMD_HEARTBEAT), tx(0u)->id);
}

/* The frames of a tick reach the drive before its control tick: an Enable
 * and a SetVelocity received together are in force in that very tick (its
 * set-point moves toward the new one), whose heartbeat already reports the
 * new state; the protocol counted them. */
void test_tick_hands_frames_to_the_protocol_before_the_drive(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&node, &cfg, &dcfg, NULL));
    inject_command(EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    inject_setvel(0.5f, 0.0f);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_tick(&node));
    TEST_ASSERT_NULL(drive_check_tick(&check, &node, false, false));
    TEST_ASSERT_EQUAL_UINT32(2u, node.proto.counters.rx_accepted);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, epac_drive_state(&node.drive));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.5f, node.drive.app.sp.cmd_vd_m_per_s);
    TEST_ASSERT_TRUE(node.drive.app.vd_used_m_per_s > 0.0f);
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.can_tx_by_cmd[EPAC_CMD_HEARTBEAT]);
    struct epac_can_heartbeat_t hb;
    const epac_can_frame_t *f = tx(0u);
    TEST_ASSERT_EQUAL_INT(0, epac_can_heartbeat_unpack(&hb, f->data, f->dlc));
    TEST_ASSERT_EQUAL_UINT8(EPAC_STATE_OPERATION_ENABLED, hb.state);
}

/* What one run sends, tick by tick: the frames' count and a hash of their
 * bytes, and each tick's status. */
typedef struct {
    uint32_t sent[RUN_TICKS];
    uint32_t hash[RUN_TICKS];
    epac_status_t status[RUN_TICKS];
    uint32_t saturated_heartbeats;
} run_log_t;

static uint32_t fnv(uint32_t h, uint32_t byte)
{
    return (h ^ byte) * 16777619u;
}

/* The run's inputs for tick k: Enable at 0, a SetVelocity every tick, the
 * velocity 1 % short of it, a PortStatus change at 120 (a missed period),
 * a ParamRead at 150, Disable at 200 and the axis still from then on (a
 * stop that ends within the run). */
static void run_inputs(uint32_t k)
{
    const float t = (float)k * 1.0e-3f;
    const float vd = 0.5f * sinf(10.0f * t);
    if (k == 0u) {
        inject_command(EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    }
    if (k == 200u) {
        inject_command(EPAC_CAN_COMMAND_COMMAND_DISABLE_CHOICE);
    }
    if (k == 150u) {
        epac_can_frame_t rd = frame(EPAC_CMD_PARAM_READ, 1u);
        rd.data[0] = (uint8_t)EPAC_PARAM_GAMMA;
        inject(&rd);
    }
    if (k == 120u) {
        fake_hal.port.tick_overruns = 1u;
    }
    inject_setvel(vd, 5.0f * cosf(10.0f * t));
    fake_hal.velocity_m_per_s = (k < 200u) ? 0.99f * vd : 0.0f;
}

static void log_tick(run_log_t *log, uint32_t k, uint32_t before, epac_status_t st)
{
    uint32_t h = 2166136261u;
    for (uint32_t n = before; n < fake_hal.can_tx_count; n++) {
        const epac_can_frame_t *f = tx(n);
        h = fnv(fnv(h, f->id), f->dlc);
        for (unsigned b = 0; b < 8u; b++) {
            h = fnv(h, f->data[b]);
        }
        if ((f->id & 0x1Fu) == EPAC_CMD_HEARTBEAT) {
            struct epac_can_heartbeat_t hb;
            TEST_ASSERT_EQUAL_INT(0, epac_can_heartbeat_unpack(&hb, f->data, f->dlc));
            log->saturated_heartbeats += hb.flag_saturated;
        }
    }
    log->sent[k] = fake_hal.can_tx_count - before;
    log->hash[k] = h;
    log->status[k] = st;
}

static void run_setup(void)
{
    fake_hal_reset();
    fake_hal.clock_step_us = 0u;
    fake_hal.force_limit_n = 40.0f;   /* the sine needs more: the limit clips */
    drive_check_init(&check);
}

/* The node's tick sends what the protocol's receive, the drive's tick, the
 * protocol's report and the queue's flush, called in that order by hand,
 * send: the same frames in every tick, and the same status.  The run has
 * telemetry, heartbeats, two state changes, an answer, a PortStatus and
 * saturation; the invariants hold after every tick. */
void test_tick_is_the_three_called_in_order(void)
{
    static run_log_t by_node;
    static run_log_t by_hand;
    memset(&by_node, 0, sizeof(by_node));
    memset(&by_hand, 0, sizeof(by_hand));

    run_setup();
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&node, &cfg, &dcfg, NULL));
    for (uint32_t k = 0; k < RUN_TICKS; k++) {
        run_inputs(k);
        const uint32_t before = fake_hal.can_tx_count;
        const epac_status_t st = epac_node_tick(&node);
        log_tick(&by_node, k, before, st);
        const char *broken = drive_check_tick(&check, &node, false, false);
        TEST_ASSERT_TRUE_MESSAGE(broken == NULL, broken ? broken : "");
        fake_hal.clock_us += TICK_US;
    }

    static epac_drive_t d;
    static epac_protocol_t p;
    static epac_txq_t q;
    run_setup();
    epac_protocol_init(&p);
    epac_txq_init(&q);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_init(&d, &cfg, &dcfg, NULL));
    for (uint32_t k = 0; k < RUN_TICKS; k++) {
        run_inputs(k);
        const uint32_t before = fake_hal.can_tx_count;
        epac_can_frame_t f;
        uint32_t taken = 0u;
        while (taken < EPAC_RX_MAX_PER_TICK && epac_hal_can_receive(&f) == EPAC_OK) {
            epac_protocol_receive(&p, &q, &d, &f);
            taken++;
        }
        epac_drive_events_t ev = 0u;
        const epac_status_t st = epac_drive_tick(&d, &ev);
        epac_protocol_report(&p, &q, &d, ev);
        (void)epac_txq_flush(&q);
        log_tick(&by_hand, k, before, st);
        fake_hal.clock_us += TICK_US;
    }

    TEST_ASSERT_TRUE(by_node.saturated_heartbeats > 0u);   /* the limit did clip */
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, epac_drive_state(&node.drive));
    TEST_ASSERT_TRUE(node.drive.counters.port_reports > 0u);
    for (uint32_t k = 0; k < RUN_TICKS; k++) {
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(by_hand.sent[k], by_node.sent[k], "frames of a tick");
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(by_hand.hash[k], by_node.hash[k], "bytes of a tick");
        TEST_ASSERT_EQUAL_INT_MESSAGE(by_hand.status[k], by_node.status[k], "status of a tick");
    }
    TEST_ASSERT_EQUAL_UINT32(by_hand.saturated_heartbeats, by_node.saturated_heartbeats);
}

/* The node's tick returns what the drive's tick returned: a failed encoder
 * read while enabled is EPAC_ERR_SENSOR. */
void test_tick_returns_the_drive_tick_status(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&node, &cfg, &dcfg, NULL));
    inject_command(EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    inject_setvel(0.0f, 0.0f);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_tick(&node));
    fake_hal.encoder_status = EPAC_ERR_SENSOR;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_SENSOR, epac_node_tick(&node));
}

/* The node's snapshot: every field the drive's snapshot has, as the drive
 * gives it, and the link's counters from the protocol and the queue. */
void test_status_is_the_drive_status_with_the_link_counters(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&node, &cfg, &dcfg, NULL));
    inject_command(EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE);
    inject_setvel(0.2f, 0.0f);
    epac_can_frame_t bad = frame(EPAC_CMD_SET_VELOCITY, 3u);   /* a DLC refusal */
    inject(&bad);
    for (int k = 0; k < 30; k++) {
        (void)epac_node_tick(&node);
        fake_hal.clock_us += TICK_US;
    }
    epac_drive_status_t ns;
    epac_drive_status_t ds;
    epac_node_status(&node, &ns);
    epac_drive_status(&node.drive, &ds);
    TEST_ASSERT_EQUAL_UINT32(3u, ns.rx.rx_frames);
    TEST_ASSERT_EQUAL_UINT32(1u, ns.rx.rej_dlc);
    TEST_ASSERT_EQUAL_MEMORY(&node.proto.counters, &ns.rx, sizeof(ns.rx));
    TEST_ASSERT_EQUAL_UINT32(node.txq.pushed, ns.tx_pushed);
    TEST_ASSERT_EQUAL_UINT32(node.txq.sent, ns.tx_sent);
    TEST_ASSERT_EQUAL_UINT32(node.txq.overflow, ns.tx_overflow);
    TEST_ASSERT_TRUE(ns.tx_sent > 0u);
    /* the rest is the drive's: with its link fields as the node's, equal */
    ds.rx = ns.rx;
    ds.tx_pushed = ns.tx_pushed;
    ds.tx_sent = ns.tx_sent;
    ds.tx_overflow = ns.tx_overflow;
    for (size_t i = 0; i < N_FIELDS; i++) {
        if (FIELDS[i].kind != 'p') {
            TEST_ASSERT_EQUAL_MEMORY_MESSAGE((const uint8_t *)&ds + FIELDS[i].offset,
                                             (const uint8_t *)&ns + FIELDS[i].offset,
                                             FIELDS[i].size, FIELDS[i].name);
        }
    }
}

/* The drive alone writes every field of the list but the link's, which it
 * reports as 0 (they are the node's): over a pattern, no drive field keeps
 * it. */
void test_drive_status_writes_its_fields_and_zeroes_the_link(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_node_init(&node, &cfg, &dcfg, NULL));
    (void)epac_node_tick(&node);
    epac_drive_status_t st;
    memset(&st, 0xA5, sizeof(st));
    epac_drive_status(&node.drive, &st);
    int checked = 0;
    const char *left = status_field_left_as(&st, 0xA5u, &checked);
    TEST_ASSERT_TRUE_MESSAGE(left == NULL, left != NULL ? left : "");
    TEST_ASSERT_EQUAL_INT(63, checked);
    TEST_ASSERT_EQUAL_UINT32(0u, st.rx.rx_frames);
    TEST_ASSERT_EQUAL_UINT32(0u, st.rx.rej_state);
    TEST_ASSERT_EQUAL_UINT32(0u, st.tx_pushed);
    TEST_ASSERT_EQUAL_UINT32(0u, st.tx_sent);
    TEST_ASSERT_EQUAL_UINT32(0u, st.tx_overflow);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_programmer_bugs_assert);
    RUN_TEST(test_init_refused_is_the_drive_status_and_queues_nothing);
    RUN_TEST(test_init_reports_the_boot_load_first);
    RUN_TEST(test_init_without_a_store_reports_nothing);
    RUN_TEST(test_tick_hands_frames_to_the_protocol_before_the_drive);
    RUN_TEST(test_tick_is_the_three_called_in_order);
    RUN_TEST(test_tick_returns_the_drive_tick_status);
    RUN_TEST(test_status_is_the_drive_status_with_the_link_counters);
    RUN_TEST(test_drive_status_writes_its_fields_and_zeroes_the_link);
    return UNITY_END();
}
