/*
 * test_protocol.c - the drive's protocol layer (firmware/src/epac_protocol.c)
 * alone: its own state, a transmit queue and a drive of the test's, no node
 * and no tick, against the fake HAL.  What the periodic frames carry at the
 * edges of the DBC's ranges (values beyond a signal's range are sent as its
 * end, counters beyond 16 bits as 65535), the heartbeat flags, what each
 * drive event turns into (flags, frames, their order), the answers, and the
 * programmer bugs that trip EPAC_ASSERT.  The frame-by-frame behaviour
 * through the node's tick (bad-frame table, state machine, timing) is in
 * tests/test_drive_frames.c and tests/test_drive.c, the wiring in
 * tests/test_node.c.
 */
#include <math.h>
#include <string.h>
#include "unity.h"
#include "expect_assert.h"
#include "epac/epac_drive.h"
#include "epac/epac_protocol.h"
#include "epac/epac_version.h"
#include "epac_can.h"
#include "epac_can_limits.h"
#include "fake_hal.h"

#define NODE 7u
#define PROTO_C "firmware/src/epac_protocol.c"

void setUp(void);
void tearDown(void);
void test_programmer_bugs_assert(void);
void test_telemetry_carries_the_snapshot_clamped_to_the_dbc(void);
void test_telemetry_d_carries_the_axis(void);
void test_heartbeat_flags_each_and_cleared(void);
void test_heartbeat_counters_saturate_at_16_bits(void);
void test_tx_overflow_flag(void);
void test_every_frame_sent_is_a_plain_data_frame(void);
void test_version_frame_fields(void);
void test_param_answers_and_counts(void);
void test_frames_that_are_not_for_us_or_malformed(void);
void test_report_without_events_sends_nothing(void);
void test_report_event_flags_wait_for_the_heartbeat(void);
void test_report_order_and_counters_after_the_other_frames(void);
void test_report_port_status_carries_the_drive_port(void);
void test_heartbeat_carries_the_drive_accessors(void);
void test_store_response_fields_and_flag(void);
void test_set_force_validated_then_the_drive_decides(void);
void test_param_codes_are_the_dbcs(void);
void test_refused_write_and_stage_are_followed_by_their_refusal(void);

static epac_config_f32_t cfg;
static epac_drive_config_t dcfg;
static epac_drive_t drive;      /* the drive the layer calls and reads */
static epac_protocol_t proto;   /* the layer under test */
static epac_txq_t txq;          /* where its frames go */

void setUp(void)
{
    fake_hal_reset();
    epac_config_default_f32(&cfg);
    epac_drive_config_default(&dcfg);
    dcfg.node_id = NODE;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_init(&drive, &cfg, &dcfg, NULL));
    epac_protocol_init(&proto);
    epac_txq_init(&txq);
}

void tearDown(void)
{
}

void test_programmer_bugs_assert(void)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    const epac_store_report_t rep = {.result = EPAC_STORE_OK};
    epac_port_status_t ps;
    memset(&ps, 0, sizeof(ps));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_init(NULL));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_receive(NULL, &txq, &drive, &f));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_receive(&proto, NULL, &drive, &f));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_receive(&proto, &txq, NULL, &f));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_receive(&proto, &txq, &drive, NULL));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_report(NULL, &txq, &drive, 0u));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_report(&proto, NULL, &drive, 0u));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_report(&proto, &txq, NULL, 0u));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_queue_telemetry(NULL, &txq, &drive));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_queue_telemetry(&proto, NULL, &drive));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_queue_telemetry(&proto, &txq, NULL));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_queue_heartbeat(NULL, &txq, &drive));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_queue_heartbeat(&proto, NULL, &drive));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_queue_heartbeat(&proto, &txq, NULL));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_queue_port_status(NULL, &txq, &drive, &ps));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_queue_port_status(&proto, NULL, &drive, &ps));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_queue_port_status(&proto, &txq, NULL, &ps));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_queue_port_status(&proto, &txq, &drive, NULL));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_queue_store_response(NULL, &txq, &drive,
                                                                    EPAC_STORE_OP_SAVE, &rep));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_queue_store_response(&proto, NULL, &drive,
                                                                    EPAC_STORE_OP_SAVE, &rep));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_queue_store_response(&proto, &txq, NULL,
                                                                    EPAC_STORE_OP_SAVE, &rep));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_queue_store_response(&proto, &txq, &drive,
                                                                    EPAC_STORE_OP_SAVE, NULL));
}

#define TOL_ENC 2e-5f   /* one step of the 1e-5 scaled telemetry signals */

/* Send what the queue holds and return the last frame sent with cmd. */
static const epac_can_frame_t *sent(unsigned cmd)
{
    (void)epac_txq_flush(&txq);
    for (uint32_t k = 0; k < fake_hal.can_tx_count && k < FAKE_HAL_CAN_TX_MAX; k++) {
        const epac_can_frame_t *f =
            &fake_hal.can_tx[(fake_hal.can_tx_count - 1u - k) % FAKE_HAL_CAN_TX_MAX];
        if (f->id == EPAC_CAN_ID(NODE, cmd)) {
            return f;
        }
    }
    TEST_ASSERT_TRUE_MESSAGE(false, "frame not sent");
    return NULL;
}

/* Send what the queue holds; the last Heartbeat / ParamStoreResponse sent. */
static struct epac_can_heartbeat_t sent_heartbeat(void)
{
    struct epac_can_heartbeat_t hb;
    const epac_can_frame_t *f = sent(EPAC_CMD_HEARTBEAT);
    TEST_ASSERT_EQUAL_INT(0, epac_can_heartbeat_unpack(&hb, f->data, f->dlc));
    return hb;
}

static struct epac_can_param_store_response_t sent_store_response(void)
{
    struct epac_can_param_store_response_t r;
    const epac_can_frame_t *f = sent(EPAC_CMD_PARAM_STORE_RESPONSE);
    TEST_ASSERT_EQUAL_INT(0, epac_can_param_store_response_unpack(&r, f->data, f->dlc));
    return r;
}

static void receive(unsigned node, unsigned cmd, uint8_t dlc, const uint8_t *data, uint8_t flags)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = EPAC_CAN_ID(node, cmd);
    f.dlc = dlc;
    f.flags = flags;
    if (data != NULL) {
        memcpy(f.data, data, 8u);
    }
    epac_protocol_receive(&proto, &txq, &drive, &f);
}

/* Put sample s where epac_drive_sample reads the control tick's values. */
static void set_sample(const epac_drive_sample_t *s)
{
    drive.app.v_meas_m_per_s = s->v_m_per_s;
    drive.app.vd_used_m_per_s = s->vd_m_per_s;
    drive.app.u_n = s->u_n;
    drive.app.comp.out.alpha_hat = s->alpha_hat;
    drive.app.comp.out.zhat_m = s->zhat_m;
    drive.app.comp.out.e_o_m_per_s = s->e_o_m_per_s;
}

/* Telemetry A/B/C carry v, v_d, u, α̂, ẑ, e_o of the snapshot under one Seq;
 * a value beyond a signal's DBC range is sent as the range's end. */
void test_telemetry_carries_the_snapshot_clamped_to_the_dbc(void)
{
    static const float scale[3] = {0.5f, 1.0e6f, -1.0e6f};
    for (int i = 0; i < 3; i++) {
        epac_drive_sample_t st;
        st.v_m_per_s = 1.5f * scale[i];
        st.vd_m_per_s = 2.0f * scale[i];
        st.u_n = -3.0f * scale[i];
        st.alpha_hat = 1.25f * scale[i];
        st.zhat_m = 4.0e-3f * scale[i];
        st.e_o_m_per_s = -0.75f * scale[i];
        set_sample(&st);
        epac_protocol_queue_telemetry(&proto, &txq, &drive);
        struct epac_can_telemetry_a_t a;
        struct epac_can_telemetry_b_t b;
        struct epac_can_telemetry_c_t c;
        const epac_can_frame_t *fa = sent(EPAC_CMD_TELEMETRY_A);
        TEST_ASSERT_EQUAL_INT(0, epac_can_telemetry_a_unpack(&a, fa->data, fa->dlc));
        const epac_can_frame_t *fb = sent(EPAC_CMD_TELEMETRY_B);
        TEST_ASSERT_EQUAL_INT(0, epac_can_telemetry_b_unpack(&b, fb->data, fb->dlc));
        const epac_can_frame_t *fc = sent(EPAC_CMD_TELEMETRY_C);
        TEST_ASSERT_EQUAL_INT(0, epac_can_telemetry_c_unpack(&c, fc->data, fc->dlc));
        TEST_ASSERT_EQUAL_UINT8((uint8_t)i, a.seq);
        TEST_ASSERT_EQUAL_UINT8((uint8_t)i, b.seq);
        TEST_ASSERT_EQUAL_UINT8((uint8_t)i, c.seq);
        TEST_ASSERT_FLOAT_WITHIN(0.0f, st.v_m_per_s, a.v);
        TEST_ASSERT_FLOAT_WITHIN(0.0f, st.u_n, b.u);
        TEST_ASSERT_FLOAT_WITHIN(0.0f, st.zhat_m, c.z_hat);
        const float vd = epac_can_telemetry_a_vd_decode(a.vd);
        const float ah = epac_can_telemetry_b_alpha_hat_decode(b.alpha_hat);
        const float eo = epac_can_telemetry_c_eo_decode(c.eo);
        if (i == 0) {   /* inside the ranges: as they are */
            TEST_ASSERT_FLOAT_WITHIN(TOL_ENC, 1.0f, vd);
            TEST_ASSERT_FLOAT_WITHIN(TOL_ENC, 0.625f, ah);
            TEST_ASSERT_FLOAT_WITHIN(TOL_ENC, -0.375f, eo);
        } else {
            const bool up = scale[i] > 0.0f;
            TEST_ASSERT_FLOAT_WITHIN(TOL_ENC, up ? EPAC_CAN_TELEMETRY_A_VD_MAX
                                                 : EPAC_CAN_TELEMETRY_A_VD_MIN, vd);
            TEST_ASSERT_FLOAT_WITHIN(TOL_ENC, up ? EPAC_CAN_TELEMETRY_B_ALPHA_HAT_MAX
                                                 : EPAC_CAN_TELEMETRY_B_ALPHA_HAT_MIN, ah);
            TEST_ASSERT_FLOAT_WITHIN(TOL_ENC, up ? EPAC_CAN_TELEMETRY_C_EO_MIN
                                                 : EPAC_CAN_TELEMETRY_C_EO_MAX, eo);
        }
    }
}

/* Each heartbeat flag bit shows as its own signal, WatchdogOn follows
 * watchdog_ms (1 ms is on), and the flags start again from 0 after each
 * heartbeat. */
void test_heartbeat_flags_each_and_cleared(void)
{
    static const uint16_t bits[] = {EPAC_HBF_RX_REJECTED, EPAC_HBF_TX_OVERFLOW, EPAC_HBF_SATURATED,
                                    EPAC_HBF_ADAPT_FROZEN, EPAC_HBF_PARAM_REFUSED, 0u};
    dcfg.watchdog_ms = 1u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_init(&drive, &cfg, &dcfg, NULL));
    for (size_t i = 0; i < sizeof(bits) / sizeof(bits[0]); i++) {
        proto.hb_flags = bits[i];
        epac_protocol_queue_heartbeat(&proto, &txq, &drive);
        TEST_ASSERT_EQUAL_UINT32(0u, proto.hb_flags);
        struct epac_can_heartbeat_t hb;
        const epac_can_frame_t *f = sent(EPAC_CMD_HEARTBEAT);
        TEST_ASSERT_EQUAL_INT(0, epac_can_heartbeat_unpack(&hb, f->data, f->dlc));
        TEST_ASSERT_EQUAL_UINT8(bits[i] == EPAC_HBF_RX_REJECTED, hb.flag_rx_rejected);
        TEST_ASSERT_EQUAL_UINT8(bits[i] == EPAC_HBF_TX_OVERFLOW, hb.flag_tx_overflow);
        TEST_ASSERT_EQUAL_UINT8(bits[i] == EPAC_HBF_SATURATED, hb.flag_saturated);
        TEST_ASSERT_EQUAL_UINT8(bits[i] == EPAC_HBF_ADAPT_FROZEN, hb.flag_adapt_frozen);
        TEST_ASSERT_EQUAL_UINT8(bits[i] == EPAC_HBF_PARAM_REFUSED, hb.flag_param_refused);
        TEST_ASSERT_EQUAL_UINT8(1u, hb.flag_watchdog_on);
        TEST_ASSERT_EQUAL_UINT8((uint8_t)i, hb.counter);
    }
}

/* TelemetryD carries the axis of the same sample (its Seq): position, state,
 * fault and the flags, each from the drive as it is; a position beyond the
 * DBC's range is sent as the range's end; without counts the position is 0
 * and FlagPositionValid clear. */
void test_telemetry_d_carries_the_axis(void)
{
    drive.app.pos_valid = true;
    drive.app.enc_res_m = 1.0e-6f;
    drive.app.pos_counts = -123456;               /* -0.123456 m */
    drive.state = EPAC_STATE_STOPPING;
    drive.stop_target = EPAC_STATE_FAULT;
    drive.fault = EPAC_FAULT_TRAVEL_LIMIT;
    drive.app.comp.out.saturated = true;
    drive.app.sp.limited = EPAC_SP_RAMP;
    epac_protocol_queue_telemetry(&proto, &txq, &drive);
    struct epac_can_telemetry_a_t a;
    struct epac_can_telemetry_d_t x;
    const epac_can_frame_t *fa = sent(EPAC_CMD_TELEMETRY_A);
    TEST_ASSERT_EQUAL_INT(0, epac_can_telemetry_a_unpack(&a, fa->data, fa->dlc));
    const epac_can_frame_t *fd = sent(EPAC_CMD_TELEMETRY_D);
    TEST_ASSERT_NOT_NULL(fd);
    TEST_ASSERT_EQUAL_UINT8(EPAC_CAN_TELEMETRY_D_LENGTH, fd->dlc);
    TEST_ASSERT_EQUAL_INT(0, epac_can_telemetry_d_unpack(&x, fd->data, fd->dlc));
    TEST_ASSERT_EQUAL_UINT8(a.seq, x.seq);
    TEST_ASSERT_FLOAT_WITHIN(1.0e-9f, -0.123456f, x.position);
    TEST_ASSERT_EQUAL_UINT8(EPAC_STATE_STOPPING, x.state);
    TEST_ASSERT_EQUAL_UINT8(EPAC_FAULT_TRAVEL_LIMIT, x.fault_code);
    TEST_ASSERT_EQUAL_UINT8(1u, x.flag_saturated);
    TEST_ASSERT_EQUAL_UINT8(1u, x.flag_travel_brake);
    TEST_ASSERT_EQUAL_UINT8(1u, x.flag_setpoint_limited);
    TEST_ASSERT_EQUAL_UINT8(1u, x.flag_position_valid);
    TEST_ASSERT_EQUAL_UINT8(0u, x.flag_model_bad);
    /* disabled: nothing is clipped, nothing brakes; beyond the range: its end */
    drive.state = EPAC_STATE_SWITCH_ON_DISABLED;
    drive.fault = EPAC_FAULT_NONE;
    drive.app.sp.limited = 0u;
    drive.app.enc_res_m = 1.0e-2f;
    drive.app.pos_counts = 1000000000;            /* 1e7 m */
    epac_protocol_queue_telemetry(&proto, &txq, &drive);
    fd = sent(EPAC_CMD_TELEMETRY_D);
    TEST_ASSERT_EQUAL_INT(0, epac_can_telemetry_d_unpack(&x, fd->data, fd->dlc));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, EPAC_CAN_TELEMETRY_D_POSITION_MAX, x.position);
    TEST_ASSERT_EQUAL_UINT8(0u, x.flag_saturated);
    TEST_ASSERT_EQUAL_UINT8(0u, x.flag_travel_brake);
    TEST_ASSERT_EQUAL_UINT8(0u, x.flag_setpoint_limited);
    drive.app.pos_valid = false;
    epac_protocol_queue_telemetry(&proto, &txq, &drive);
    fd = sent(EPAC_CMD_TELEMETRY_D);
    TEST_ASSERT_EQUAL_INT(0, epac_can_telemetry_d_unpack(&x, fd->data, fd->dlc));
    TEST_ASSERT_EQUAL_UINT8(0u, x.flag_position_valid);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, x.position);
}

/* The 32-bit counters go into 16-bit signals as min(count, 65535). */
void test_heartbeat_counters_saturate_at_16_bits(void)
{
    static const uint32_t n[] = {0xFFFEu, 0xFFFFu, 0x10000u, 0x12345u};
    static const uint16_t want[] = {0xFFFEu, 0xFFFFu, 0xFFFFu, 0xFFFFu};
    for (size_t i = 0; i < 4u; i++) {
        proto.counters.rx_rejected = n[i];
        txq.overflow = n[i];
        epac_protocol_queue_heartbeat(&proto, &txq, &drive);
        struct epac_can_heartbeat_t hb;
        const epac_can_frame_t *f = sent(EPAC_CMD_HEARTBEAT);
        TEST_ASSERT_EQUAL_INT(0, epac_can_heartbeat_unpack(&hb, f->data, f->dlc));
        TEST_ASSERT_EQUAL_UINT16(want[i], hb.rx_error_count);
        TEST_ASSERT_EQUAL_UINT16(want[i], hb.tx_overflow_count);
    }
}

/* A frame the full queue cannot take sets TxOverflow; one it takes does not. */
void test_tx_overflow_flag(void)
{
    fake_hal.can_tx_budget = 0;
    for (uint32_t k = 0; k < 4u; k++) {   /* 16 low frames: exactly the room */
        epac_protocol_queue_telemetry(&proto, &txq, &drive);
    }
    TEST_ASSERT_EQUAL_UINT32(0u, proto.hb_flags & EPAC_HBF_TX_OVERFLOW);
    epac_protocol_queue_telemetry(&proto, &txq, &drive);   /* 20 > 16 */
    TEST_ASSERT_EQUAL_UINT32(EPAC_HBF_TX_OVERFLOW, proto.hb_flags & EPAC_HBF_TX_OVERFLOW);
}

/* Everything the drive sends is a standard data frame: no EXT, RTR or ERR. */
void test_every_frame_sent_is_a_plain_data_frame(void)
{
    epac_protocol_queue_telemetry(&proto, &txq, &drive);
    epac_protocol_queue_heartbeat(&proto, &txq, &drive);
    receive(NODE, EPAC_CMD_VERSION_QUERY, 0u, NULL, 0u);
    const uint8_t rd[8] = {(uint8_t)EPAC_PARAM_K};
    receive(NODE, EPAC_CMD_PARAM_READ, 1u, rd, 0u);
    (void)epac_txq_flush(&txq);
    TEST_ASSERT_EQUAL_UINT32(7u, fake_hal.can_tx_count);
    for (uint32_t k = 0; k < fake_hal.can_tx_count; k++) {
        TEST_ASSERT_EQUAL_UINT32(0u, fake_hal.can_tx[k].flags);
        TEST_ASSERT_TRUE(fake_hal.can_tx[k].id <= 0x7FFu);
    }
}

void test_version_frame_fields(void)
{
    receive(NODE, EPAC_CMD_VERSION_QUERY, 0u, NULL, 0u);
    struct epac_can_version_t v;
    const epac_can_frame_t *f = sent(EPAC_CMD_VERSION);
    TEST_ASSERT_EQUAL_INT(0, epac_can_version_unpack(&v, f->data, f->dlc));
    TEST_ASSERT_EQUAL_UINT8(EPAC_FW_VERSION_MAJOR, v.fw_major);
    TEST_ASSERT_EQUAL_UINT8(EPAC_FW_VERSION_MINOR, v.fw_minor);
    TEST_ASSERT_EQUAL_UINT8(EPAC_FW_VERSION_PATCH, v.fw_patch);
    TEST_ASSERT_EQUAL_UINT8(EPAC_PROTOCOL_VERSION, v.protocol_version);
    TEST_ASSERT_EQUAL_UINT8(NODE, v.node_id);
    TEST_ASSERT_EQUAL_UINT8(EPAC_CAN_VERSION_NUMERIC_FLOAT32_CHOICE, v.numeric);
    TEST_ASSERT_EQUAL_UINT16(EPAC_DEVICE_TYPE, v.device_type);
}

/* A good read or write is an accepted frame and raises no ParamRefused; an
 * unknown id is answered with the value 0; a short ParamRead is a DLC
 * refusal. */
void test_param_answers_and_counts(void)
{
    uint8_t data[8] = {0};
    struct epac_can_param_write_t w = {.param_id = (uint8_t)EPAC_PARAM_K, .value = 50.0f};
    TEST_ASSERT_EQUAL_INT(8, epac_can_param_write_pack(data, &w, sizeof(data)));
    receive(NODE, EPAC_CMD_PARAM_WRITE, 8u, data, 0u);
    const uint8_t rd[8] = {(uint8_t)EPAC_PARAM_K};
    receive(NODE, EPAC_CMD_PARAM_READ, 1u, rd, 0u);
    TEST_ASSERT_EQUAL_UINT32(2u, proto.counters.rx_accepted);
    TEST_ASSERT_EQUAL_UINT32(0u, proto.counters.rx_rejected);
    TEST_ASSERT_EQUAL_UINT32(0u, proto.hb_flags & EPAC_HBF_PARAM_REFUSED);
    struct epac_can_param_response_t r;
    const epac_can_frame_t *f = sent(EPAC_CMD_PARAM_RESPONSE);
    TEST_ASSERT_EQUAL_INT(0, epac_can_param_response_unpack(&r, f->data, f->dlc));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 50.0f, r.value);
    const uint8_t unk[8] = {200u};
    receive(NODE, EPAC_CMD_PARAM_READ, 1u, unk, 0u);
    f = sent(EPAC_CMD_PARAM_RESPONSE);
    TEST_ASSERT_EQUAL_INT(0, epac_can_param_response_unpack(&r, f->data, f->dlc));
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_UNKNOWN_ID, r.status);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, r.value);
    receive(NODE, EPAC_CMD_PARAM_READ, 0u, rd, 0u);
    TEST_ASSERT_EQUAL_UINT32(1u, proto.counters.rej_dlc);
}

/* Frames not for this node or malformed: a lower node's Enable is ignored;
 * id 0x7FF (broadcast, cmd 31) is refused as unknown; cmd ids 22..31 are no
 * command (a SetVelocity on cmd 22 is refused); an RTR SetVelocity with a good
 * payload is refused and not applied; DLC 9..15 of an unused cmd is a DLC
 * refusal; a SetVelocity beyond the DBC's range is refused even when v_max
 * would allow it. */
void test_frames_that_are_not_for_us_or_malformed(void)
{
    const uint8_t en[8] = {EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE};
    receive(NODE - 1u, EPAC_CMD_COMMAND, 1u, en, 0u);
    TEST_ASSERT_EQUAL_UINT32(1u, proto.counters.rx_ignored);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_SWITCH_ON_DISABLED, drive.state);
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = 0x7FFu;
    epac_protocol_receive(&proto, &txq, &drive, &f);
    TEST_ASSERT_EQUAL_UINT32(1u, proto.counters.rej_unknown);
    uint8_t sv[8] = {0};
    struct epac_can_set_velocity_t m = {.vd = 1.0f, .vd_dot = 0.0f};
    TEST_ASSERT_EQUAL_INT(8, epac_can_set_velocity_pack(sv, &m, sizeof(sv)));
    receive(NODE, 22u, 8u, sv, 0u);   /* the first cmd id not in use */
    TEST_ASSERT_EQUAL_UINT32(2u, proto.counters.rej_unknown);
    receive(NODE, EPAC_CMD_SET_VELOCITY, 8u, sv, EPAC_CAN_FLAG_RTR);
    TEST_ASSERT_EQUAL_UINT32(3u, proto.counters.rej_unknown);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, drive.app.sp.cmd_vd_m_per_s);
    receive(NODE, 15u, 9u, NULL, 0u);
    TEST_ASSERT_EQUAL_UINT32(1u, proto.counters.rej_dlc);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_param_write(&drive, EPAC_PARAM_V_MAX, 90.0f, NULL));
    m.vd = 85.0f;   /* beyond the DBC range of +-80 m/s */
    TEST_ASSERT_EQUAL_INT(8, epac_can_set_velocity_pack(sv, &m, sizeof(sv)));
    receive(NODE, EPAC_CMD_SET_VELOCITY, 8u, sv, 0u);
    TEST_ASSERT_EQUAL_UINT32(1u, proto.counters.rej_range);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, drive.app.sp.cmd_vd_m_per_s);
}

/* No event, no frame and no flag: the layer only reports what the tick said. */
void test_report_without_events_sends_nothing(void)
{
    epac_protocol_report(&proto, &txq, &drive, 0u);
    TEST_ASSERT_EQUAL_UINT32(0u, txq.pushed);
    TEST_ASSERT_EQUAL_UINT32(0u, proto.hb_flags);
    TEST_ASSERT_EQUAL_UINT8(0u, proto.telemetry_seq);
    TEST_ASSERT_EQUAL_UINT8(0u, proto.hb_counter);
}

/* Saturated, AdaptFrozen and PortAlarm are collected from every tick's
 * events and shown by the next heartbeat, then start afresh; the events
 * that are no flags raise none. */
void test_report_event_flags_wait_for_the_heartbeat(void)
{
    static const struct {
        epac_drive_events_t ev;
        uint16_t flag;
    } map[] = {
        {EPAC_DRIVE_EV_SATURATED, EPAC_HBF_SATURATED},
        {EPAC_DRIVE_EV_ADAPT_FROZEN, EPAC_HBF_ADAPT_FROZEN},
        {EPAC_DRIVE_EV_PORT_ALARM, EPAC_HBF_PORT_ALARM},
        {EPAC_DRIVE_EV_STATE_CHANGED, 0u},
    };
    for (size_t i = 0; i < sizeof(map) / sizeof(map[0]); i++) {
        epac_protocol_report(&proto, &txq, &drive, map[i].ev);
        TEST_ASSERT_EQUAL_UINT32(map[i].flag, proto.hb_flags);
        TEST_ASSERT_EQUAL_UINT32(0u, txq.pushed - txq.sent);   /* no frame yet */
        epac_protocol_report(&proto, &txq, &drive, 0u);        /* a later tick */
        TEST_ASSERT_EQUAL_UINT32(map[i].flag, proto.hb_flags); /* kept */
        epac_protocol_report(&proto, &txq, &drive, EPAC_DRIVE_EV_HEARTBEAT);
        TEST_ASSERT_EQUAL_UINT32(0u, proto.hb_flags);
        const struct epac_can_heartbeat_t hb = sent_heartbeat();
        TEST_ASSERT_EQUAL_UINT8(map[i].flag == EPAC_HBF_SATURATED, hb.flag_saturated);
        TEST_ASSERT_EQUAL_UINT8(map[i].flag == EPAC_HBF_ADAPT_FROZEN, hb.flag_adapt_frozen);
        TEST_ASSERT_EQUAL_UINT8(map[i].flag == EPAC_HBF_PORT_ALARM, hb.flag_port_alarm);
        TEST_ASSERT_EQUAL_UINT8(0u, hb.flag_rx_rejected);
        TEST_ASSERT_EQUAL_UINT8(0u, hb.flag_tx_overflow);
    }
    /* a tick's own flag and its heartbeat: in that very heartbeat */
    epac_protocol_report(&proto, &txq, &drive, EPAC_DRIVE_EV_SATURATED | EPAC_DRIVE_EV_HEARTBEAT);
    TEST_ASSERT_EQUAL_UINT8(1u, sent_heartbeat().flag_saturated);
}

/* One tick's report queues telemetry, then the heartbeat, then the
 * PortStatus: the heartbeat level goes out first, heartbeat before
 * PortStatus, and the heartbeat's overflow count and flag already include
 * the telemetry this very report could not queue. */
void test_report_order_and_counters_after_the_other_frames(void)
{
    fake_hal.can_tx_budget = 0;   /* the bus takes nothing: everything waits */
    for (uint32_t k = 0; k < 4u; k++) {   /* 16 low frames: the low level is full */
        epac_protocol_queue_telemetry(&proto, &txq, &drive);
    }
    TEST_ASSERT_EQUAL_UINT32(0u, txq.overflow);
    epac_protocol_report(&proto, &txq, &drive,
                         EPAC_DRIVE_EV_TELEMETRY | EPAC_DRIVE_EV_HEARTBEAT |
                             EPAC_DRIVE_EV_PORT_STATUS);
    TEST_ASSERT_EQUAL_UINT32(4u, txq.overflow);   /* the report's 4 telemetry frames */
    TEST_ASSERT_EQUAL_UINT32(2u, epac_txq_pending(&txq, EPAC_TXQ_STATUS));
    TEST_ASSERT_EQUAL_UINT8(5u, proto.telemetry_seq);
    fake_hal.can_tx_budget = -1;
    (void)epac_txq_flush(&txq);
    TEST_ASSERT_EQUAL_UINT32(18u, fake_hal.can_tx_count);
    TEST_ASSERT_EQUAL_UINT32(EPAC_CAN_ID(NODE, EPAC_CMD_HEARTBEAT), fake_hal.can_tx[0].id);
    TEST_ASSERT_EQUAL_UINT32(EPAC_CAN_ID(NODE, EPAC_CMD_PORT_STATUS), fake_hal.can_tx[1].id);
    TEST_ASSERT_EQUAL_UINT32(EPAC_CAN_ID(NODE, EPAC_CMD_TELEMETRY_A), fake_hal.can_tx[2].id);
    struct epac_can_heartbeat_t hb;
    TEST_ASSERT_EQUAL_INT(0, epac_can_heartbeat_unpack(&hb, fake_hal.can_tx[0].data,
                                                       fake_hal.can_tx[0].dlc));
    TEST_ASSERT_EQUAL_UINT8(1u, hb.flag_tx_overflow);
    TEST_ASSERT_EQUAL_UINT16(4u, hb.tx_overflow_count);
}

/* The PortStatus a report sends is the port's status the drive polled
 * (epac_drive_port), each field in its signal, counters saturated. */
void test_report_port_status_carries_the_drive_port(void)
{
    drive.port.can_tec = 200u;
    drive.port.can_rec = 17u;
    drive.port.can_error_passive = true;
    drive.port.can_bus_off = false;
    drive.port.can_bus_off_count = 300u;       /* beyond 8 bits */
    drive.port.can_rx_overflow = 70000u;       /* beyond 16 bits */
    drive.port.tick_overruns = 12u;
    drive.port.clock = EPAC_CLOCK_INTERNAL_PLL;
    epac_protocol_report(&proto, &txq, &drive, EPAC_DRIVE_EV_PORT_STATUS);
    struct epac_can_port_status_t ps;
    const epac_can_frame_t *f = sent(EPAC_CMD_PORT_STATUS);
    TEST_ASSERT_EQUAL_INT(0, epac_can_port_status_unpack(&ps, f->data, f->dlc));
    TEST_ASSERT_EQUAL_UINT8(200u, ps.can_tec);
    TEST_ASSERT_EQUAL_UINT8(17u, ps.can_rec);
    TEST_ASSERT_EQUAL_UINT8(1u, ps.flag_error_passive);
    TEST_ASSERT_EQUAL_UINT8(0u, ps.flag_bus_off);
    TEST_ASSERT_EQUAL_UINT8(255u, ps.bus_off_count);
    TEST_ASSERT_EQUAL_UINT16(65535u, ps.rx_overflow_count);
    TEST_ASSERT_EQUAL_UINT16(12u, ps.tick_overrun_count);
    TEST_ASSERT_EQUAL_UINT8(EPAC_CLOCK_INTERNAL_PLL, ps.clock_source);
    TEST_ASSERT_EQUAL_UINT32(1u, fake_hal.can_tx_count);   /* no heartbeat without its event */
}

/* The heartbeat's State, FaultCode and FlagParamStoreBad are the drive's
 * as its read-only API gives them, and its id is the drive's node. */
void test_heartbeat_carries_the_drive_accessors(void)
{
    drive.state = EPAC_STATE_FAULT;
    drive.fault = EPAC_FAULT_SENSOR;
    drive.store_bad = true;
    epac_protocol_queue_heartbeat(&proto, &txq, &drive);
    const struct epac_can_heartbeat_t hb = sent_heartbeat();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STATE_FAULT, hb.state);
    TEST_ASSERT_EQUAL_UINT8(EPAC_FAULT_SENSOR, hb.fault_code);
    TEST_ASSERT_EQUAL_UINT8(1u, hb.flag_param_store_bad);
    TEST_ASSERT_EQUAL_UINT8(epac_drive_watchdog_on(&drive) ? 1u : 0u, hb.flag_watchdog_on);
}

/* A ParamStoreResponse carries the op and the report; a result other than
 * Ok raises ParamRefused, an Ok one does not. */
void test_store_response_fields_and_flag(void)
{
    const epac_store_report_t ok = {.result = EPAC_STORE_OK, .count = 9u,
                                    .bad_param = EPAC_PARAM_NONE, .seq = 0x01020304u};
    epac_protocol_queue_store_response(&proto, &txq, &drive, EPAC_STORE_OP_SAVE, &ok);
    TEST_ASSERT_EQUAL_UINT32(0u, proto.hb_flags);
    struct epac_can_param_store_response_t r = sent_store_response();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_OP_SAVE, r.op);
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_OK, r.status);
    TEST_ASSERT_EQUAL_UINT8(9u, r.count);
    TEST_ASSERT_EQUAL_UINT32(0x01020304u, r.seq);
    const epac_store_report_t bad = {.result = EPAC_STORE_INVALID, .count = 3u,
                                     .bad_param = EPAC_PARAM_K, .seq = 7u};
    epac_protocol_queue_store_response(&proto, &txq, &drive, EPAC_STORE_OP_BOOT, &bad);
    TEST_ASSERT_EQUAL_UINT32(EPAC_HBF_PARAM_REFUSED, proto.hb_flags);
    r = sent_store_response();
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_OP_BOOT, r.op);
    TEST_ASSERT_EQUAL_UINT8(EPAC_STORE_INVALID, r.status);
    TEST_ASSERT_EQUAL_UINT8((uint8_t)EPAC_PARAM_K, r.bad_param_id);
}

/* SetForce: the DLC (4, protocol 6's frame without the rate, is one of the
 * wrong ones), NaN/Inf and the DBC's range of either signal are the layer's
 * checks, each counted by its reason and flagged; a valid frame goes to the
 * drive, which refuses it outside the force mode and while disabled (state)
 * and takes it in the force mode, enabled (accepted, f_d and its rate set). */
void test_set_force_validated_then_the_drive_decides(void)
{
    uint8_t d[8] = {0};
    struct epac_can_set_force_t m = {.force = 12.0f, .force_rate = 0.0f};
    TEST_ASSERT_EQUAL_INT(8, epac_can_set_force_pack(d, &m, sizeof(d)));
    receive(NODE, EPAC_CMD_SET_FORCE, 4u, d, 0u);
    receive(NODE, EPAC_CMD_SET_FORCE, 7u, d, 0u);
    TEST_ASSERT_EQUAL_UINT32(2u, proto.counters.rej_dlc);
    receive(NODE, EPAC_CMD_SET_FORCE, 8u, d, 0u);   /* adaptive mode */
    TEST_ASSERT_EQUAL_UINT32(1u, proto.counters.rej_state);
    static const float bad[] = {NAN, INFINITY, -INFINITY};
    for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
        m.force = bad[i];
        (void)epac_can_set_force_pack(d, &m, sizeof(d));
        receive(NODE, EPAC_CMD_SET_FORCE, 8u, d, 0u);
        m.force = 12.0f;
        m.force_rate = bad[i];
        (void)epac_can_set_force_pack(d, &m, sizeof(d));
        receive(NODE, EPAC_CMD_SET_FORCE, 8u, d, 0u);
        m.force_rate = 0.0f;
    }
    TEST_ASSERT_EQUAL_UINT32(6u, proto.counters.rej_not_finite);
    m.force = EPAC_CAN_SET_FORCE_FORCE_MAX * 1.01f;
    (void)epac_can_set_force_pack(d, &m, sizeof(d));
    receive(NODE, EPAC_CMD_SET_FORCE, 8u, d, 0u);
    m.force = -EPAC_CAN_SET_FORCE_FORCE_MAX * 1.01f;
    (void)epac_can_set_force_pack(d, &m, sizeof(d));
    receive(NODE, EPAC_CMD_SET_FORCE, 8u, d, 0u);
    m.force = 12.0f;
    m.force_rate = EPAC_CAN_SET_FORCE_FORCE_RATE_MAX * 1.01f;
    (void)epac_can_set_force_pack(d, &m, sizeof(d));
    receive(NODE, EPAC_CMD_SET_FORCE, 8u, d, 0u);
    m.force_rate = -1.0f;   /* the DBC's range starts at 0 */
    (void)epac_can_set_force_pack(d, &m, sizeof(d));
    receive(NODE, EPAC_CMD_SET_FORCE, 8u, d, 0u);
    TEST_ASSERT_EQUAL_UINT32(4u, proto.counters.rej_range);
    TEST_ASSERT_EQUAL_UINT32(13u, proto.counters.rx_rejected);
    TEST_ASSERT_TRUE((proto.hb_flags & EPAC_HBF_RX_REJECTED) != 0u);
    /* the force mode: refused while disabled, taken enabled */
    cfg.mode = EPAC_MODE_FORCE;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_init(&drive, &cfg, &dcfg, NULL));
    m.force = EPAC_CAN_SET_FORCE_FORCE_MAX;   /* the ranges' ends are in them */
    m.force_rate = EPAC_CAN_SET_FORCE_FORCE_RATE_MAX;
    (void)epac_can_set_force_pack(d, &m, sizeof(d));
    receive(NODE, EPAC_CMD_SET_FORCE, 8u, d, 0u);
    TEST_ASSERT_EQUAL_UINT32(2u, proto.counters.rej_state);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_command(&drive, EPAC_DRIVE_CMD_ENABLE));
    receive(NODE, EPAC_CMD_SET_FORCE, 8u, d, 0u);
    TEST_ASSERT_EQUAL_UINT32(1u, proto.counters.rx_accepted);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, EPAC_CAN_SET_FORCE_FORCE_MAX, drive.app.fd_n);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, EPAC_CAN_SET_FORCE_FORCE_RATE_MAX, drive.app.fd_rate_n_per_s);
    /* and SetVelocity is refused there */
    uint8_t sv[8] = {0};
    const struct epac_can_set_velocity_t v = {.vd = 0.5f, .vd_dot = 0.0f};
    (void)epac_can_set_velocity_pack(sv, &v, sizeof(sv));
    receive(NODE, EPAC_CMD_SET_VELOCITY, 8u, sv, 0u);
    TEST_ASSERT_EQUAL_UINT32(3u, proto.counters.rej_state);
    TEST_ASSERT_EQUAL_UINT32(15u, proto.counters.rx_rejected);
}

/* The firmware's command ids, statuses, operations and constraint codes
 * are the DBC's (the codec's generated ids and value tables). */
void test_param_codes_are_the_dbcs(void)
{
    TEST_ASSERT_EQUAL_UINT32(EPAC_CAN_PARAM_STAGE_FRAME_ID & 0x1Fu, EPAC_CMD_PARAM_STAGE);
    TEST_ASSERT_EQUAL_UINT32(EPAC_CAN_PARAM_COMMIT_FRAME_ID & 0x1Fu, EPAC_CMD_PARAM_COMMIT);
    TEST_ASSERT_EQUAL_UINT32(EPAC_CAN_PARAM_COMMIT_RESPONSE_FRAME_ID & 0x1Fu,
                             EPAC_CMD_PARAM_COMMIT_RESPONSE);
    TEST_ASSERT_EQUAL_UINT32(EPAC_CAN_PARAM_REFUSAL_FRAME_ID & 0x1Fu, EPAC_CMD_PARAM_REFUSAL);
    TEST_ASSERT_EQUAL_INT(EPAC_CAN_PARAM_RESPONSE_STATUS_UNSTABLE_CHOICE, EPAC_PSTATUS_UNSTABLE);
    TEST_ASSERT_EQUAL_INT(EPAC_CAN_PARAM_RESPONSE_STATUS_INCONSISTENT_CHOICE,
                          EPAC_PSTATUS_INCONSISTENT);
    TEST_ASSERT_EQUAL_INT(EPAC_CAN_PARAM_RESPONSE_STATUS_PORT_REFUSED_CHOICE,
                          EPAC_PSTATUS_PORT_REFUSED);
    TEST_ASSERT_EQUAL_INT(EPAC_CAN_PARAM_RESPONSE_STATUS_NO_STAGE_CHOICE, EPAC_PSTATUS_NO_STAGE);
    TEST_ASSERT_EQUAL_INT(EPAC_CAN_PARAM_RESPONSE_STATUS_STAGE_OPEN_CHOICE,
                          EPAC_PSTATUS_STAGE_OPEN);
    TEST_ASSERT_EQUAL_INT(EPAC_CAN_PARAM_RESPONSE_STATUS_COUNT_MISMATCH_CHOICE,
                          EPAC_PSTATUS_COUNT_MISMATCH);
    TEST_ASSERT_EQUAL_INT(EPAC_CAN_PARAM_RESPONSE_OP_STAGE_CHOICE, EPAC_POP_STAGE);
    TEST_ASSERT_EQUAL_INT(EPAC_CAN_PARAM_COMMIT_OP_BEGIN_CHOICE, EPAC_COMMIT_OP_BEGIN);
    TEST_ASSERT_EQUAL_INT(EPAC_CAN_PARAM_COMMIT_OP_COMMIT_CHOICE, EPAC_COMMIT_OP_COMMIT);
    TEST_ASSERT_EQUAL_INT(EPAC_CAN_PARAM_COMMIT_OP_ABORT_CHOICE, EPAC_COMMIT_OP_ABORT);
    TEST_ASSERT_EQUAL_INT(EPAC_CAN_PARAM_COMMIT_OP_DEFAULTS_CHOICE, EPAC_COMMIT_OP_DEFAULTS);
    static const struct {
        int dbc;
        epac_constraint_t fw;
    } c[] = {
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_NONE_CHOICE, EPAC_CONSTRAINT_NONE},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_FINITE_CHOICE, EPAC_CONSTRAINT_FINITE},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_MIN_CHOICE, EPAC_CONSTRAINT_MIN},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_MAX_CHOICE, EPAC_CONSTRAINT_MAX},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_INTEGER_CHOICE, EPAC_CONSTRAINT_INTEGER},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_SIGN_CHOICE, EPAC_CONSTRAINT_SIGN},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_FS_AT_LEAST_FC_CHOICE, EPAC_CONSTRAINT_FS_GE_FC},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_OBSERVER_L1_CHOICE, EPAC_CONSTRAINT_OBSERVER_L1},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_OBSERVER_L2_CHOICE, EPAC_CONSTRAINT_OBSERVER_L2},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_VELOCITY_LOOP_CHOICE, EPAC_CONSTRAINT_VELOCITY_LOOP},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_OBSERVER_STEP_CHOICE, EPAC_CONSTRAINT_OBSERVER_STEP},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_ADAPT_LOOP_CHOICE, EPAC_CONSTRAINT_ADAPT_LOOP},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_ROBUST_PREDICTOR_CHOICE,
         EPAC_CONSTRAINT_ROBUST_PREDICTOR},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_PI_LOOP_CHOICE, EPAC_CONSTRAINT_PI_LOOP},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_TELEMETRY_RATE_CHOICE, EPAC_CONSTRAINT_TELEMETRY_RATE},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_BRAKE_CHOICE, EPAC_CONSTRAINT_BRAKE},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_PORT_CHOICE, EPAC_CONSTRAINT_PORT},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_STAGE_NEVER_CHOICE, EPAC_CONSTRAINT_STAGE_NEVER},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_STAGE_CLOSED_CHOICE, EPAC_CONSTRAINT_STAGE_CLOSED},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_STAGE_ABORTED_CHOICE, EPAC_CONSTRAINT_STAGE_ABORTED},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_STAGE_EXPIRED_CHOICE, EPAC_CONSTRAINT_STAGE_EXPIRED},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_STAGE_LEFT_STATE_CHOICE,
         EPAC_CONSTRAINT_STAGE_LEFT_STATE},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_STAGE_COUNT_CHOICE, EPAC_CONSTRAINT_STAGE_COUNT},
        {EPAC_CAN_PARAM_REFUSAL_CONSTRAINT_STAGE_OPEN_CHOICE, EPAC_CONSTRAINT_STAGE_OPEN},
    };
    TEST_ASSERT_EQUAL_UINT32((uint32_t)EPAC_CONSTRAINT_COUNT, sizeof(c) / sizeof(c[0]));
    for (size_t i = 0; i < sizeof(c) / sizeof(c[0]); i++) {
        TEST_ASSERT_EQUAL_INT(c[i].dbc, (int)c[i].fw);
        TEST_ASSERT_TRUE(epac_can_param_refusal_constraint_is_in_range((uint8_t)c[i].fw));
        TEST_ASSERT_TRUE(epac_can_param_commit_response_constraint_is_in_range((uint8_t)c[i].fw));
    }
}

/* A refused ParamWrite is answered by its ParamResponse and then its
 * ParamRefusal (both counted as one refused frame: rej_range); a refused
 * ParamStage with no stage open likewise (rej_state); a ParamCommit with a
 * DLC other than 2 is a DLC refusal and answered by nothing. */
void test_refused_write_and_stage_are_followed_by_their_refusal(void)
{
    uint8_t data[8] = {0};
    struct epac_can_param_write_t w = {.param_id = (uint8_t)EPAC_PARAM_L2, .value = 1.5f};
    TEST_ASSERT_EQUAL_INT(8, epac_can_param_write_pack(data, &w, sizeof(data)));
    const uint32_t p0 = txq.pushed;
    receive(NODE, EPAC_CMD_PARAM_WRITE, 8u, data, 0u);
    TEST_ASSERT_EQUAL_UINT32(1u, proto.counters.rej_range);
    TEST_ASSERT_EQUAL_UINT32(2u, txq.pushed - p0);   /* ParamResponse, ParamRefusal */
    struct epac_can_param_refusal_t r;
    const epac_can_frame_t *f = sent(EPAC_CMD_PARAM_REFUSAL);
    TEST_ASSERT_NOT_NULL(f);
    TEST_ASSERT_EQUAL_INT(0, epac_can_param_refusal_unpack(&r, f->data, f->dlc));
    TEST_ASSERT_EQUAL_UINT8(EPAC_PARAM_L2, r.param_id);
    TEST_ASSERT_EQUAL_UINT8(EPAC_POP_WRITE, r.op);
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_UNSTABLE, r.status);
    TEST_ASSERT_EQUAL_UINT8(EPAC_CONSTRAINT_OBSERVER_L2, r.constraint);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 1.0f, r.bound);
    struct epac_can_param_stage_t stg = {.param_id = (uint8_t)EPAC_PARAM_K, .value = 50.0f};
    TEST_ASSERT_EQUAL_INT(8, epac_can_param_stage_pack(data, &stg, sizeof(data)));
    receive(NODE, EPAC_CMD_PARAM_STAGE, 8u, data, 0u);
    TEST_ASSERT_EQUAL_UINT32(1u, proto.counters.rej_state);
    f = sent(EPAC_CMD_PARAM_REFUSAL);
    TEST_ASSERT_EQUAL_INT(0, epac_can_param_refusal_unpack(&r, f->data, f->dlc));
    TEST_ASSERT_EQUAL_UINT8(EPAC_POP_STAGE, r.op);
    TEST_ASSERT_EQUAL_UINT8(EPAC_PSTATUS_NO_STAGE, r.status);
    TEST_ASSERT_EQUAL_UINT8(EPAC_CONSTRAINT_STAGE_NEVER, r.constraint);
    const uint32_t pushed = txq.pushed;
    receive(NODE, EPAC_CMD_PARAM_COMMIT, 1u, data, 0u);
    TEST_ASSERT_EQUAL_UINT32(1u, proto.counters.rej_dlc);
    TEST_ASSERT_EQUAL_UINT32(pushed, txq.pushed);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_programmer_bugs_assert);
    RUN_TEST(test_telemetry_carries_the_snapshot_clamped_to_the_dbc);
    RUN_TEST(test_telemetry_d_carries_the_axis);
    RUN_TEST(test_heartbeat_flags_each_and_cleared);
    RUN_TEST(test_heartbeat_counters_saturate_at_16_bits);
    RUN_TEST(test_tx_overflow_flag);
    RUN_TEST(test_every_frame_sent_is_a_plain_data_frame);
    RUN_TEST(test_version_frame_fields);
    RUN_TEST(test_param_answers_and_counts);
    RUN_TEST(test_frames_that_are_not_for_us_or_malformed);
    RUN_TEST(test_report_without_events_sends_nothing);
    RUN_TEST(test_report_event_flags_wait_for_the_heartbeat);
    RUN_TEST(test_report_order_and_counters_after_the_other_frames);
    RUN_TEST(test_report_port_status_carries_the_drive_port);
    RUN_TEST(test_heartbeat_carries_the_drive_accessors);
    RUN_TEST(test_store_response_fields_and_flag);
    RUN_TEST(test_set_force_validated_then_the_drive_decides);
    RUN_TEST(test_param_codes_are_the_dbcs);
    RUN_TEST(test_refused_write_and_stage_are_followed_by_their_refusal);
    return UNITY_END();
}
