/*
 * test_pil_link.c - the PIL link (hal/pil/epac_pil_link.c): CRC check value,
 * framing, TICK and REPLY round trips bit for bit, refusal of bad lengths
 * and fields, and the receiver's resynchronisation after noise, a corrupted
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
                          .enc_status = 0u, .n_rx = 2u };
    const float v = -3.25e-3f;
    memcpy(&t.enc_value, &v, sizeof(v));
    t.rx[0] = can(0x21u, 8u, 10u);
    t.rx[1] = can(0x7E0u, 1u, 2u);
    uint8_t payload[EPAC_PIL_MAX_PAYLOAD];
    const size_t n = epac_pil_put_tick(payload, &t);
    TEST_ASSERT_EQUAL_UINT32(15u + 2u * 14u, (uint32_t)n);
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
    p[14] = 9u;                                                 /* n_rx > 8 */
    TEST_ASSERT_FALSE(epac_pil_get_tick(p, n, &back));
    p[14] = 1u;
    p[15 + 4] = 9u;                                             /* dlc 9 */
    TEST_ASSERT_FALSE(epac_pil_get_tick(p, n, &back));
    p[15 + 4] = 8u;
    p[8] = 2u;                                                  /* unknown encoder kind */
    TEST_ASSERT_FALSE(epac_pil_get_tick(p, n, &back));
    p[8] = 0u;
    TEST_ASSERT_TRUE(epac_pil_get_tick(p, n, &back));
    uint8_t frame[EPAC_PIL_MAX_FRAME];
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)epac_pil_frame(frame, EPAC_PIL_TICK, p, 256u));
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

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_crc16_check_value);
    RUN_TEST(test_tick_roundtrip);
    RUN_TEST(test_reply_roundtrip);
    RUN_TEST(test_bad_payloads_refused);
    RUN_TEST(test_receiver_resyncs);
    RUN_TEST(test_receiver_every_bit_flip);
    return UNITY_END();
}
