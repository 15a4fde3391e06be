/*
 * test_f405_can.c - the pure parts of the bxCAN driver
 * (hal/stm32f405/f405_can_util.c): bit timing at 1 Mbit/s from the APB1
 * clocks the port can run at, the acceptance filters (our node's 32 ids and
 * the broadcast ids pass; other nodes, extended ids do not), and the
 * bounded receive ring (order, overflow counted, wrap of its counters).
 */
#include "unity.h"

#include <stdint.h>
#include <string.h>

#include "epac/epac_protocol.h"
#include "stm32f405/f405_can_util.h"

void setUp(void);
void tearDown(void);
void test_timing_42mhz_1mbit(void);
void test_timing_16mhz_1mbit(void);
void test_timing_impossible(void);
void test_filters_node_and_broadcast(void);
void test_ring_order_and_overflow(void);
void test_ring_counter_wrap(void);

static f405_can_ring_t ring;

void setUp(void)
{
    f405_can_ring_init(&ring);
}

void tearDown(void)
{
}

void test_timing_42mhz_1mbit(void)
{
    f405_can_timing_t t;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, f405_can_timing(42000000u, 1000000u, &t));
    TEST_ASSERT_EQUAL_UINT16(3u, t.brp);
    TEST_ASSERT_EQUAL_UINT8(14u, t.tq_per_bit);
    TEST_ASSERT_EQUAL_UINT8(11u, t.ts1);
    TEST_ASSERT_EQUAL_UINT8(2u, t.ts2);
    TEST_ASSERT_EQUAL_UINT8(2u, t.sjw);
    TEST_ASSERT_EQUAL_UINT16(857u, t.sample_permille);
    /* BRP-1 = 2, TS1-1 = 10 at 19:16, TS2-1 = 1 at 22:20, SJW-1 = 1 at 25:24 */
    TEST_ASSERT_EQUAL_HEX32(0x011A0002u, t.btr);
    TEST_ASSERT_EQUAL_UINT32(42000000u, (uint32_t)t.brp * t.tq_per_bit * 1000000u);
}

void test_timing_16mhz_1mbit(void)
{
    f405_can_timing_t t;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, f405_can_timing(16000000u, 1000000u, &t));
    TEST_ASSERT_EQUAL_UINT16(1u, t.brp);
    TEST_ASSERT_EQUAL_UINT8(16u, t.tq_per_bit);
    TEST_ASSERT_EQUAL_UINT16(875u, t.sample_permille);
    TEST_ASSERT_EQUAL_UINT8(13u, t.ts1);
    TEST_ASSERT_EQUAL_UINT8(2u, t.ts2);
}

void test_timing_impossible(void)
{
    f405_can_timing_t t;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, f405_can_timing(7000000u, 1000000u, &t));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, f405_can_timing(42000000u, 0u, &t));
}

void test_filters_node_and_broadcast(void)
{
    const uint8_t node = 5u;
    const uint32_t f_node = f405_can_filter16((uint16_t)EPAC_CAN_ID(node, 0u), 0x7E0u);
    const uint32_t f_bcast = f405_can_filter16((uint16_t)EPAC_CAN_ID(EPAC_NODE_BROADCAST, 0u), 0x7E0u);
    for (uint32_t id = 0u; id <= 0x7FFu; id++) {
        const bool pass = f405_can_filter16_passes(f_node, id, false, false) ||
                          f405_can_filter16_passes(f_bcast, id, false, false);
        const uint32_t n = id >> 5;
        TEST_ASSERT_TRUE_MESSAGE(pass == (n == node || n == EPAC_NODE_BROADCAST),
                                 "filter passes the wrong ids");
        /* remote frames are passed to the drive, which refuses and counts them */
        TEST_ASSERT_TRUE(f405_can_filter16_passes(f_node, id, false, true) == (n == node));
    }
    /* extended frames never pass, whatever their bits */
    for (uint32_t k = 0u; k < 4096u; k++) {
        const uint32_t ext = (k * 0x9E3779B1u) & 0x1FFFFFFFu;
        TEST_ASSERT_FALSE(f405_can_filter16_passes(f_node, ext, true, false));
        TEST_ASSERT_FALSE(f405_can_filter16_passes(f_bcast, ext, true, false));
    }
    /* an extended id whose top 11 bits equal ours still fails (IDE compared) */
    TEST_ASSERT_FALSE(f405_can_filter16_passes(f_node, (EPAC_CAN_ID(node, 1u)) << 18, true, false));
}

static epac_can_frame_t frame_n(uint32_t n)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = n & 0x7FFu;
    f.dlc = 8u;
    f.data[0] = (uint8_t)n;
    f.data[7] = (uint8_t)(n >> 8);
    return f;
}

void test_ring_order_and_overflow(void)
{
    epac_can_frame_t f;
    TEST_ASSERT_FALSE(f405_can_ring_pop(&ring, &f));
    for (uint32_t i = 0u; i < F405_CAN_RING_LEN; i++) {
        const epac_can_frame_t in = frame_n(i);
        TEST_ASSERT_TRUE(f405_can_ring_push(&ring, &in));
    }
    const epac_can_frame_t extra = frame_n(999u);
    TEST_ASSERT_FALSE(f405_can_ring_push(&ring, &extra));
    TEST_ASSERT_FALSE(f405_can_ring_push(&ring, &extra));
    TEST_ASSERT_EQUAL_UINT32(2u, ring.overflow);
    for (uint32_t i = 0u; i < F405_CAN_RING_LEN; i++) {
        TEST_ASSERT_TRUE(f405_can_ring_pop(&ring, &f));
        const epac_can_frame_t want = frame_n(i);
        TEST_ASSERT_EQUAL_MEMORY(&want, &f, sizeof(f));
    }
    TEST_ASSERT_FALSE(f405_can_ring_pop(&ring, &f));
}

void test_ring_counter_wrap(void)
{
    ring.head = 0xFFFFFFFEu;     /* as after 2^32 - 2 frames */
    ring.tail = 0xFFFFFFFEu;
    epac_can_frame_t f;
    for (uint32_t i = 0u; i < 5u; i++) {
        const epac_can_frame_t in = frame_n(100u + i);
        TEST_ASSERT_TRUE(f405_can_ring_push(&ring, &in));
    }
    for (uint32_t i = 0u; i < 5u; i++) {
        TEST_ASSERT_TRUE(f405_can_ring_pop(&ring, &f));
        TEST_ASSERT_EQUAL_UINT8((uint8_t)(100u + i), f.data[0]);
    }
    TEST_ASSERT_FALSE(f405_can_ring_pop(&ring, &f));
    TEST_ASSERT_EQUAL_UINT32(0u, ring.overflow);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_timing_42mhz_1mbit);
    RUN_TEST(test_timing_16mhz_1mbit);
    RUN_TEST(test_timing_impossible);
    RUN_TEST(test_filters_node_and_broadcast);
    RUN_TEST(test_ring_order_and_overflow);
    RUN_TEST(test_ring_counter_wrap);
    return UNITY_END();
}
