/*
 * test_pil_link.c - the PIL link (hal/pil/epac_pil_link.c): CRC check value,
 * framing, TICK and REPLY round trips bit for bit, the status snapshot's
 * every field, refusal of bad lengths and fields, the header rules of every
 * type, and the receiver's resynchronisation after noise, a corrupted
 * frame and a frame cut short.
 */
#include "unity.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "pil/epac_pil_link.h"

void setUp(void);
void tearDown(void);
void test_crc16_check_value(void);
void test_tick_roundtrip(void);
void test_reply_roundtrip(void);
void test_bad_payloads_refused(void);
void test_receiver_resyncs(void);
void test_receiver_every_bit_flip(void);
void test_status_roundtrip(void);
void test_new_headers(void);
void test_overlong_length_dropped(void);

static epac_pil_rx_t rx;

void setUp(void)
{
    epac_pil_rx_init(&rx);
}

void tearDown(void)
{
}

static epac_can_frame_t can(uint32_t id, uint8_t dlc, uint8_t fill)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = id;
    f.dlc = dlc;
    for (uint8_t i = 0; i < dlc; i++) {
        f.data[i] = (uint8_t)(fill + i);
    }
    return f;
}

static void assert_same_can(const epac_can_frame_t *a, const epac_can_frame_t *b)
{
    TEST_ASSERT_EQUAL_UINT32(a->id, b->id);
    TEST_ASSERT_EQUAL_UINT8(a->dlc, b->dlc);
    TEST_ASSERT_EQUAL_UINT8(a->flags, b->flags);
    TEST_ASSERT_EQUAL_HEX8_ARRAY(a->data, b->data, 8u);
}

void test_crc16_check_value(void)
{
    const uint8_t s[] = "123456789";
    TEST_ASSERT_EQUAL_UINT16(0x29B1u, epac_pil_crc16(0xFFFFu, s, 9u));
}

/* Feed a whole buffer; the number of frames completed, the last kept. */
static uint32_t feed(const uint8_t *b, size_t n, uint8_t *type, uint8_t *payload, size_t *len)
{
    uint32_t frames = 0u;
    for (size_t i = 0; i < n; i++) {
        const uint8_t *p = NULL;
        size_t l = 0u;
        if (epac_pil_rx_push(&rx, b[i], type, &p, &l)) {
            memcpy(payload, p, l);
            *len = l;
            frames++;
        }
    }
    return frames;
}

void test_tick_roundtrip(void)
{
    epac_pil_tick_t t = { .seq = 123456u, .time_us = 0xFFFFFF00u, .enc_kind = 0u,
                          .enc_status = 0u, .count_kind = 1u, .count = 0xFFFFFFF6u, .n_rx = 2u };
    const float v = -3.25e-3f;
    memcpy(&t.enc_value, &v, sizeof(v));
    t.rx[0] = can(0x21u, 8u, 10u);
    t.rx[1] = can(0x7E0u, 1u, 2u);
    uint8_t payload[EPAC_PIL_MAX_PAYLOAD];
    const size_t n = epac_pil_put_tick(payload, &t);
    TEST_ASSERT_EQUAL_UINT32(20u + 2u * 14u, (uint32_t)n);
    uint8_t frame[EPAC_PIL_MAX_FRAME];
    const size_t fn = epac_pil_frame(frame, EPAC_PIL_TICK, payload, n);
    uint8_t type = 0u;
    uint8_t got[EPAC_PIL_MAX_PAYLOAD];
    size_t len = 0u;
    TEST_ASSERT_EQUAL_UINT32(1u, feed(frame, fn, &type, got, &len));
    TEST_ASSERT_EQUAL_UINT8(EPAC_PIL_TICK, type);
    epac_pil_tick_t back;
    TEST_ASSERT_TRUE(epac_pil_get_tick(got, len, &back));
    TEST_ASSERT_EQUAL_UINT32(t.seq, back.seq);
    TEST_ASSERT_EQUAL_UINT32(t.time_us, back.time_us);
    TEST_ASSERT_EQUAL_UINT32(t.enc_value, back.enc_value);
    TEST_ASSERT_EQUAL_UINT8(2u, back.n_rx);
    assert_same_can(&t.rx[0], &back.rx[0]);
    assert_same_can(&t.rx[1], &back.rx[1]);
}

void test_reply_roundtrip(void)
{
    epac_pil_reply_t r = { .seq = 7u, .status = 9u, .state = 1u, .fault = 0u, .amp_enable = 1u,
                           .u_n = 1006.125f, .v_m_per_s = -9.5f, .zhat_m = 1.5e-6f,
                           .vhat_m_per_s = 0.25f, .alpha_hat = 0.684f, .exec_instr = 901u,
                           .n_tx = 8u };
    for (uint8_t i = 0; i < 8u; i++) {
        r.tx[i] = can(0x28u + i, 8u, (uint8_t)(i * 16u));
    }
    uint8_t payload[EPAC_PIL_MAX_PAYLOAD];
    const size_t n = epac_pil_put_reply(payload, &r);
    TEST_ASSERT_TRUE(n <= EPAC_PIL_MAX_PAYLOAD);
    epac_pil_reply_t back;
    TEST_ASSERT_TRUE(epac_pil_get_reply(payload, n, &back));
    TEST_ASSERT_EQUAL_MEMORY(&r.u_n, &back.u_n, sizeof(float));
    TEST_ASSERT_EQUAL_MEMORY(&r.zhat_m, &back.zhat_m, sizeof(float));
    TEST_ASSERT_EQUAL_MEMORY(&r.alpha_hat, &back.alpha_hat, sizeof(float));
    TEST_ASSERT_EQUAL_UINT32(901u, back.exec_instr);
    TEST_ASSERT_EQUAL_UINT8(1u, back.amp_enable);
    assert_same_can(&r.tx[7], &back.tx[7]);
}

void test_bad_payloads_refused(void)
{
    epac_pil_tick_t t = { .seq = 1u, .n_rx = 1u };
    t.rx[0] = can(0x21u, 8u, 0u);
    uint8_t p[EPAC_PIL_MAX_PAYLOAD];
    const size_t n = epac_pil_put_tick(p, &t);
    epac_pil_tick_t back;
    TEST_ASSERT_FALSE(epac_pil_get_tick(p, n - 1u, &back));     /* short */
    TEST_ASSERT_FALSE(epac_pil_get_tick(p, 10u, &back));
    p[19] = 9u;                                                 /* n_rx > 8 */
    TEST_ASSERT_FALSE(epac_pil_get_tick(p, n, &back));
    p[19] = 1u;
    p[20 + 4] = 9u;                                             /* dlc 9 */
    TEST_ASSERT_FALSE(epac_pil_get_tick(p, n, &back));
    p[20 + 4] = 8u;
    p[8] = 2u;                                                  /* unknown encoder kind */
    TEST_ASSERT_FALSE(epac_pil_get_tick(p, n, &back));
    p[8] = 0u;
    p[14] = 2u;                                                 /* unknown count kind */
    TEST_ASSERT_FALSE(epac_pil_get_tick(p, n, &back));
    p[14] = 0u;
    TEST_ASSERT_TRUE(epac_pil_get_tick(p, n, &back));
    uint8_t frame[EPAC_PIL_MAX_FRAME];
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)epac_pil_frame(frame, EPAC_PIL_TICK, p,
                                                          EPAC_PIL_MAX_PAYLOAD + 1u));
}

void test_receiver_resyncs(void)
{
    uint8_t stream[600];
    size_t at = 0u;
    const uint8_t noise[5] = { 0x00u, 0x11u, EPAC_PIL_SOF, 0x05u, 0x42u };
    memcpy(&stream[at], noise, sizeof(noise));       /* garbage with a false SOF */
    at += sizeof(noise);
    const uint8_t pl[4] = { 1u, 2u, 3u, 4u };
    size_t fn = epac_pil_frame(&stream[at], EPAC_PIL_HELLO, pl, 4u);
    stream[at + 4u] ^= 0xFFu;                        /* corrupt the first frame */
    at += fn;
    at += epac_pil_frame(&stream[at], EPAC_PIL_QUIT, NULL, 0u);
    at += epac_pil_frame(&stream[at], EPAC_PIL_HELLO, pl, 4u);
    uint8_t type = 0u;
    uint8_t got[EPAC_PIL_MAX_PAYLOAD];
    size_t len = 0u;
    const uint32_t frames = feed(stream, at, &type, got, &len);
    TEST_ASSERT_EQUAL_UINT32(2u, frames);            /* the two good ones */
    TEST_ASSERT_EQUAL_UINT8(EPAC_PIL_HELLO, type);
    TEST_ASSERT_EQUAL_UINT32(4u, (uint32_t)len);
    TEST_ASSERT_EQUAL_HEX8_ARRAY(pl, got, 4u);
    TEST_ASSERT_GREATER_OR_EQUAL_INT(2, (int)rx.crc_errors);
}

void test_receiver_every_bit_flip(void)
{
    const uint8_t pl[4] = { 9u, 8u, 7u, 6u };
    uint8_t frame[16];
    const size_t fn = epac_pil_frame(frame, EPAC_PIL_HELLO, pl, 4u);
    uint32_t accepted_bad = 0u;
    for (size_t byte = 0; byte < fn; byte++) {
        for (unsigned bit = 0; bit < 8u; bit++) {
            epac_pil_rx_init(&rx);
            uint8_t f2[16];
            memcpy(f2, frame, fn);
            f2[byte] ^= (uint8_t)(1u << bit);
            uint8_t type = 0u;
            uint8_t got[EPAC_PIL_MAX_PAYLOAD];
            size_t len = 0u;
            /* the damaged frame, then a good one: only the good one may pass */
            const uint32_t n1 = feed(f2, fn, &type, got, &len);
            const uint32_t n2 = feed(frame, fn, &type, got, &len);
            accepted_bad += n1;
            TEST_ASSERT_EQUAL_UINT32(1u, n2);
            TEST_ASSERT_EQUAL_HEX8_ARRAY(pl, got, 4u);
        }
    }
    TEST_ASSERT_EQUAL_UINT32(0u, accepted_bad);
}

void test_status_roundtrip(void)
{
    epac_drive_status_t st;
    memset(&st, 0, sizeof(st));
    st.state = EPAC_STATE_FAULT;
    st.fault = EPAC_FAULT_OVERSPEED;
    st.saturated = true;
    st.store_bad = true;
    st.tick_count = 0x01020304u;
    st.v_m_per_s = -1.5f;
    st.vd_m_per_s = 2.25f;
    st.vd_dot_m_per_s2 = -100.0f;
    st.u_n = 1006.0625f;
    st.vhat_m_per_s = 1.0e-7f;
    st.zhat_m = -3.0e-6f;
    st.alpha_hat = 0.6843f;
    st.e_o_m_per_s = NAN;   /* carried as bits */
    uint32_t *counters[] = {
        &st.drive.watchdog_trips, &st.drive.param_writes, &st.drive.telemetry_samples,
        &st.drive.heartbeats, &st.drive.param_saves, &st.drive.param_loads,
        &st.drive.port_reports, &st.rx.rx_frames, &st.rx.rx_accepted, &st.rx.rx_rejected,
        &st.rx.rx_ignored, &st.rx.rx_error_frames, &st.rx.rej_dlc, &st.rx.rej_unknown,
        &st.rx.rej_not_finite, &st.rx.rej_range, &st.rx.rej_state, &st.tx_pushed, &st.tx_sent,
        &st.tx_overflow, &st.app.ticks, &st.app.sensor_faults, &st.app.actuator_faults,
        &st.app.comp_faults, &st.app.overspeed, &st.app.exec_us_max, &st.comp.steps,
        &st.comp.input_rejects, &st.comp.saturations, &st.comp.diverged, &st.adapt_frozen,
        &st.port.can_bus_off_count, &st.port.can_rx_overflow, &st.port.tick_overruns,
        &st.store_boot.seq, &st.drive.travel_stops, &st.app.travel_stops,
    };
    const size_t n_counters = sizeof(counters) / sizeof(counters[0]);
    for (size_t i = 0; i < n_counters; i++) {
        *counters[i] = 0xA0000000u + (uint32_t)i * 0x00010203u;   /* each its own value */
    }
    st.port.can_tec = 200u;
    st.port.can_rec = 7u;
    st.port.can_error_passive = true;
    st.port.can_bus_off = false;
    st.port.clock = EPAC_CLOCK_INTERNAL;
    st.store_boot.result = EPAC_STORE_INVALID;
    st.store_boot.count = 21u;
    st.store_boot.bad_param = EPAC_PARAM_L2;
    st.pos_m = -0.125f;
    st.pos_valid = true;
    st.stop_target = EPAC_STATE_QUICK_STOP_ACTIVE;
    st.setpoint_limited = 0x05u;
    uint8_t p[EPAC_PIL_MAX_PAYLOAD];
    TEST_ASSERT_EQUAL_UINT32(EPAC_PIL_STATUS_BYTES, (uint32_t)epac_pil_put_status(p, &st));
    epac_drive_status_t back;
    TEST_ASSERT_TRUE(epac_pil_get_status(p, EPAC_PIL_STATUS_BYTES, &back));
    TEST_ASSERT_EQUAL_INT(st.state, back.state);
    TEST_ASSERT_EQUAL_INT(st.fault, back.fault);
    TEST_ASSERT_TRUE(back.saturated && back.store_bad);
    TEST_ASSERT_EQUAL_UINT32(st.tick_count, back.tick_count);
    TEST_ASSERT_EQUAL_MEMORY(&st.v_m_per_s, &back.v_m_per_s, sizeof(float));
    TEST_ASSERT_EQUAL_MEMORY(&st.vd_m_per_s, &back.vd_m_per_s, sizeof(float));
    TEST_ASSERT_EQUAL_MEMORY(&st.vd_dot_m_per_s2, &back.vd_dot_m_per_s2, sizeof(float));
    TEST_ASSERT_EQUAL_MEMORY(&st.u_n, &back.u_n, sizeof(float));
    TEST_ASSERT_EQUAL_MEMORY(&st.vhat_m_per_s, &back.vhat_m_per_s, sizeof(float));
    TEST_ASSERT_EQUAL_MEMORY(&st.zhat_m, &back.zhat_m, sizeof(float));
    TEST_ASSERT_EQUAL_MEMORY(&st.alpha_hat, &back.alpha_hat, sizeof(float));
    TEST_ASSERT_EQUAL_MEMORY(&st.e_o_m_per_s, &back.e_o_m_per_s, sizeof(float));
    /* every counter lands in its own field */
    const epac_drive_status_t *bp = &back;
    for (size_t i = 0; i < n_counters; i++) {
        const size_t off = (size_t)((const uint8_t *)counters[i] - (const uint8_t *)&st);
        uint32_t v = 0u;
        memcpy(&v, (const uint8_t *)bp + off, sizeof(v));
        TEST_ASSERT_EQUAL_HEX32(*counters[i], v);
    }
    TEST_ASSERT_EQUAL_UINT8(200u, back.port.can_tec);
    TEST_ASSERT_EQUAL_UINT8(7u, back.port.can_rec);
    TEST_ASSERT_TRUE(back.port.can_error_passive);
    TEST_ASSERT_FALSE(back.port.can_bus_off);
    TEST_ASSERT_EQUAL_INT(EPAC_CLOCK_INTERNAL, back.port.clock);
    TEST_ASSERT_EQUAL_INT(EPAC_STORE_INVALID, back.store_boot.result);
    TEST_ASSERT_EQUAL_UINT8(21u, back.store_boot.count);
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_L2, back.store_boot.bad_param);
    TEST_ASSERT_EQUAL_MEMORY(&st.pos_m, &back.pos_m, sizeof(float));
    TEST_ASSERT_TRUE(back.pos_valid);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_QUICK_STOP_ACTIVE, back.stop_target);
    TEST_ASSERT_EQUAL_UINT8(0x05u, back.setpoint_limited);
    /* refusals: length, a state / fault / clock / store result that is none */
    TEST_ASSERT_FALSE(epac_pil_get_status(p, EPAC_PIL_STATUS_BYTES - 1u, &back));
    p[0] = 5u;
    TEST_ASSERT_FALSE(epac_pil_get_status(p, EPAC_PIL_STATUS_BYTES, &back));
    p[0] = 4u;
    p[1] = 8u;
    TEST_ASSERT_FALSE(epac_pil_get_status(p, EPAC_PIL_STATUS_BYTES, &back));
    p[1] = 7u;
    p[EPAC_PIL_STATUS_BYTES - 28u] = 3u;   /* clock */
    TEST_ASSERT_FALSE(epac_pil_get_status(p, EPAC_PIL_STATUS_BYTES, &back));
    p[EPAC_PIL_STATUS_BYTES - 28u] = 2u;
    p[EPAC_PIL_STATUS_BYTES - 24u] = 7u;   /* store result */
    TEST_ASSERT_FALSE(epac_pil_get_status(p, EPAC_PIL_STATUS_BYTES, &back));
    p[EPAC_PIL_STATUS_BYTES - 24u] = 5u;
    p[EPAC_PIL_STATUS_BYTES - 11u] = 5u;   /* stop target */
    TEST_ASSERT_FALSE(epac_pil_get_status(p, EPAC_PIL_STATUS_BYTES, &back));
    p[EPAC_PIL_STATUS_BYTES - 11u] = 4u;
    TEST_ASSERT_TRUE(epac_pil_get_status(p, EPAC_PIL_STATUS_BYTES, &back));
}

/* A frame of type with len payload bytes: is it received? */
static bool received(uint8_t type, size_t len)
{
    uint8_t pl[EPAC_PIL_MAX_PAYLOAD];
    memset(pl, 0x5A, sizeof(pl));
    uint8_t frame[EPAC_PIL_MAX_FRAME];
    const size_t fn = epac_pil_frame(frame, type, pl, len);
    epac_pil_rx_init(&rx);
    uint8_t t = 0u;
    uint8_t got[EPAC_PIL_MAX_PAYLOAD];
    size_t n = 0u;
    return feed(frame, fn, &t, got, &n) == 1u && t == type && n == len;
}

void test_new_headers(void)
{
    TEST_ASSERT_TRUE(received(EPAC_PIL_STATUS, 4u + EPAC_PIL_STATUS_BYTES));
    TEST_ASSERT_FALSE(received(EPAC_PIL_STATUS, 3u + EPAC_PIL_STATUS_BYTES));
    TEST_ASSERT_TRUE(received(EPAC_PIL_SETUP, 4u + 16u + 8u * 23u));
    TEST_ASSERT_TRUE(received(EPAC_PIL_SETUP, 4u + 16u));
    TEST_ASSERT_FALSE(received(EPAC_PIL_SETUP, 4u + 17u));
    TEST_ASSERT_FALSE(received(EPAC_PIL_SETUP, 3u));
    TEST_ASSERT_TRUE(received(EPAC_PIL_STORE, 1u));
    TEST_ASSERT_TRUE(received(EPAC_PIL_STORE, 1u + 37u));   /* a damaged record as it is */
    TEST_ASSERT_FALSE(received(EPAC_PIL_STORE, 0u));
    TEST_ASSERT_TRUE(received(EPAC_PIL_READY, 4u));
    TEST_ASSERT_FALSE(received(EPAC_PIL_READY, 5u));
    TEST_ASSERT_TRUE(received(EPAC_PIL_STORE_WRITE, 16u + 8u * 21u));
    TEST_ASSERT_FALSE(received(EPAC_PIL_STORE_WRITE, 20u));
    TEST_ASSERT_TRUE(received(EPAC_PIL_STORE_ACK, 1u));
    TEST_ASSERT_FALSE(received(EPAC_PIL_STORE_ACK, 0u));
    TEST_ASSERT_TRUE(received(EPAC_PIL_SETTINGS_QUERY, 0u));
    TEST_ASSERT_FALSE(received(EPAC_PIL_SETTINGS_QUERY, 1u));
    TEST_ASSERT_TRUE(received(EPAC_PIL_SETTINGS, 16u + 8u * 23u));
    TEST_ASSERT_FALSE(received(EPAC_PIL_SETTINGS, 15u));
    TEST_ASSERT_FALSE(received(0x55u, 0u));   /* no such type */
    /* beyond 255 bytes (the u16 length): a record of every parameter (33
     * entries, the robust mode's included) and the largest stored record */
    TEST_ASSERT_TRUE(received(EPAC_PIL_SETUP, 4u + 16u + 8u * 43u));
    TEST_ASSERT_TRUE(received(EPAC_PIL_SETTINGS, 16u + 8u * 43u));
    TEST_ASSERT_TRUE(received(EPAC_PIL_STORE, 1u + 16u + 8u * 64u));
    TEST_ASSERT_TRUE(received(EPAC_PIL_STORE, EPAC_PIL_MAX_PAYLOAD));
}

/* A header whose length is beyond EPAC_PIL_MAX_PAYLOAD (it would not fit
 * the receiver's buffer) is dropped at once, and the frame behind it is
 * received: the length bytes are little-endian, low byte first. */
void test_overlong_length_dropped(void)
{
    uint8_t stream[64];
    const size_t big = EPAC_PIL_MAX_PAYLOAD + 1u;
    stream[0] = EPAC_PIL_SOF;
    stream[1] = EPAC_PIL_STORE;             /* a type that takes any length >= 1 */
    stream[2] = (uint8_t)big;
    stream[3] = (uint8_t)(big >> 8);
    const uint8_t pl[4] = { 1u, 2u, 3u, 4u };
    const size_t fn = epac_pil_frame(&stream[4], EPAC_PIL_HELLO, pl, 4u);
    TEST_ASSERT_EQUAL_UINT32(10u, (uint32_t)fn);   /* 4 header + 4 + CRC */
    TEST_ASSERT_EQUAL_UINT8(4u, stream[4 + 2]);
    TEST_ASSERT_EQUAL_UINT8(0u, stream[4 + 3]);
    epac_pil_rx_init(&rx);
    uint8_t type = 0u;
    uint8_t got[EPAC_PIL_MAX_PAYLOAD];
    size_t len = 0u;
    TEST_ASSERT_EQUAL_UINT32(1u, feed(stream, 4u + fn, &type, got, &len));
    TEST_ASSERT_EQUAL_UINT8(EPAC_PIL_HELLO, type);
    TEST_ASSERT_EQUAL_HEX8_ARRAY(pl, got, 4u);
    TEST_ASSERT_EQUAL_UINT32(1u, rx.crc_errors);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_crc16_check_value);
    RUN_TEST(test_tick_roundtrip);
    RUN_TEST(test_reply_roundtrip);
    RUN_TEST(test_bad_payloads_refused);
    RUN_TEST(test_receiver_resyncs);
    RUN_TEST(test_receiver_every_bit_flip);
    RUN_TEST(test_status_roundtrip);
    RUN_TEST(test_new_headers);
    RUN_TEST(test_overlong_length_dropped);
    return UNITY_END();
}
