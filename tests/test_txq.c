/*
 * test_txq.c - the drive's three-level transmit queue (firmware/src/epac_txq.c)
 * against the fake HAL: exact capacity, what an overflow drops and counts,
 * order within a level, high before low, a busy HAL, and the invariant
 * pushed == sent + queued after every call; a NULL queue or frame and a
 * level outside the enum trip EPAC_ASSERT.
 */
#include <string.h>
#include "unity.h"
#include "epac/epac_txq.h"
#include "expect_assert.h"
#include "fake_hal.h"

void setUp(void);
void tearDown(void);
void test_capacity_is_exactly_16_per_level(void);
void test_overflow_drops_the_new_frame_and_keeps_order(void);
void test_high_level_first(void);
void test_status_level_is_never_displaced_by_answers(void);
void test_busy_hal_keeps_order_and_resumes(void);
void test_levels_are_independent(void);
void test_programmer_bugs_assert(void);
void test_a_refused_high_frame_holds_the_low_level(void);

static epac_txq_t q;

void setUp(void)
{
    fake_hal_reset();
    epac_txq_init(&q);
}

void tearDown(void)
{
}

static epac_can_frame_t frame(uint32_t id)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = id;
    f.dlc = 1u;
    f.data[0] = (uint8_t)id;
    return f;
}

static void check_invariant(void)
{
    TEST_ASSERT_EQUAL_UINT32(q.pushed, q.sent + epac_txq_pending(&q, EPAC_TXQ_STATUS) +
                                           epac_txq_pending(&q, EPAC_TXQ_HIGH) +
                                           epac_txq_pending(&q, EPAC_TXQ_LOW));
    TEST_ASSERT_EQUAL_UINT32(fake_hal.can_tx_count, q.sent);
}

void test_capacity_is_exactly_16_per_level(void)
{
    TEST_ASSERT_EQUAL_UINT32(16u, EPAC_TXQ_LEN);
    fake_hal.can_tx_budget = 0;   /* nothing leaves */
    for (uint32_t i = 0; i < EPAC_TXQ_LEN; i++) {
        const epac_can_frame_t f = frame(i);
        TEST_ASSERT_TRUE(epac_txq_push(&q, EPAC_TXQ_LOW, &f));
        check_invariant();
    }
    TEST_ASSERT_EQUAL_UINT32(0u, q.overflow);
    const epac_can_frame_t extra = frame(99u);
    TEST_ASSERT_FALSE(epac_txq_push(&q, EPAC_TXQ_LOW, &extra));
    TEST_ASSERT_EQUAL_UINT32(1u, q.overflow);
    TEST_ASSERT_EQUAL_UINT32(EPAC_TXQ_LEN, epac_txq_pending(&q, EPAC_TXQ_LOW));
    check_invariant();
}

/* The 17th frame is the one dropped: the 16 queued go out in push order. */
void test_overflow_drops_the_new_frame_and_keeps_order(void)
{
    fake_hal.can_tx_budget = 0;
    for (uint32_t i = 0; i < EPAC_TXQ_LEN + 3u; i++) {
        const epac_can_frame_t f = frame(0x100u + i);
        (void)epac_txq_push(&q, EPAC_TXQ_HIGH, &f);
    }
    TEST_ASSERT_EQUAL_UINT32(3u, q.overflow);
    fake_hal.can_tx_budget = -1;
    TEST_ASSERT_EQUAL_UINT32(EPAC_TXQ_LEN, epac_txq_flush(&q));
    check_invariant();
    for (uint32_t i = 0; i < EPAC_TXQ_LEN; i++) {
        TEST_ASSERT_EQUAL_HEX32(0x100u + i, fake_hal.can_tx[i].id);
    }
}

void test_high_level_first(void)
{
    const epac_can_frame_t lo1 = frame(1u);
    const epac_can_frame_t lo2 = frame(2u);
    const epac_can_frame_t hi = frame(3u);
    const epac_can_frame_t hb = frame(4u);
    TEST_ASSERT_TRUE(epac_txq_push(&q, EPAC_TXQ_LOW, &lo1));
    TEST_ASSERT_TRUE(epac_txq_push(&q, EPAC_TXQ_LOW, &lo2));
    TEST_ASSERT_TRUE(epac_txq_push(&q, EPAC_TXQ_HIGH, &hi));
    TEST_ASSERT_TRUE(epac_txq_push(&q, EPAC_TXQ_STATUS, &hb));
    TEST_ASSERT_EQUAL_UINT32(4u, epac_txq_flush(&q));
    TEST_ASSERT_EQUAL_HEX32(4u, fake_hal.can_tx[0].id);
    TEST_ASSERT_EQUAL_HEX32(3u, fake_hal.can_tx[1].id);
    TEST_ASSERT_EQUAL_HEX32(1u, fake_hal.can_tx[2].id);
    TEST_ASSERT_EQUAL_HEX32(2u, fake_hal.can_tx[3].id);
    check_invariant();
}

/* The status level has room of its own: a high level filled with answers
 * neither refuses a heartbeat nor sends before it. */
void test_status_level_is_never_displaced_by_answers(void)
{
    fake_hal.can_tx_budget = 0;
    for (uint32_t i = 0; i < EPAC_TXQ_LEN + 4u; i++) {
        const epac_can_frame_t a = frame(0x300u + i);
        (void)epac_txq_push(&q, EPAC_TXQ_HIGH, &a);
    }
    TEST_ASSERT_EQUAL_UINT32(4u, q.overflow);
    const epac_can_frame_t hb = frame(0x2u);
    TEST_ASSERT_TRUE(epac_txq_push(&q, EPAC_TXQ_STATUS, &hb));
    fake_hal.can_tx_budget = 1;
    TEST_ASSERT_EQUAL_UINT32(1u, epac_txq_flush(&q));
    TEST_ASSERT_EQUAL_HEX32(0x2u, fake_hal.can_tx[0].id);
    TEST_ASSERT_EQUAL_UINT32(EPAC_TXQ_LEN, epac_txq_pending(&q, EPAC_TXQ_HIGH));
    check_invariant();
}

/* The HAL takes two frames, then is busy: the rest waits, in order, and a
 * busy high level holds the low level back too. */
void test_busy_hal_keeps_order_and_resumes(void)
{
    for (uint32_t i = 0; i < 4u; i++) {
        const epac_can_frame_t h = frame(0x10u + i);
        const epac_can_frame_t l = frame(0x20u + i);
        TEST_ASSERT_TRUE(epac_txq_push(&q, EPAC_TXQ_HIGH, &h));
        TEST_ASSERT_TRUE(epac_txq_push(&q, EPAC_TXQ_LOW, &l));
    }
    fake_hal.can_tx_budget = 2;
    TEST_ASSERT_EQUAL_UINT32(2u, epac_txq_flush(&q));
    TEST_ASSERT_EQUAL_UINT32(2u, epac_txq_pending(&q, EPAC_TXQ_HIGH));
    TEST_ASSERT_EQUAL_UINT32(4u, epac_txq_pending(&q, EPAC_TXQ_LOW));
    check_invariant();
    fake_hal.can_tx_budget = -1;
    TEST_ASSERT_EQUAL_UINT32(6u, epac_txq_flush(&q));
    const uint32_t want[8] = {0x10u, 0x11u, 0x12u, 0x13u, 0x20u, 0x21u, 0x22u, 0x23u};
    for (uint32_t i = 0; i < 8u; i++) {
        TEST_ASSERT_EQUAL_HEX32(want[i], fake_hal.can_tx[i].id);
    }
    TEST_ASSERT_EQUAL_UINT32(0u, epac_txq_flush(&q));
    check_invariant();
}

/* A full low level does not refuse high frames; the ring wraps cleanly. */
void test_levels_are_independent(void)
{
    fake_hal.can_tx_budget = 0;
    for (uint32_t i = 0; i < EPAC_TXQ_LEN; i++) {
        const epac_can_frame_t l = frame(0x200u + i);
        (void)epac_txq_push(&q, EPAC_TXQ_LOW, &l);
    }
    const epac_can_frame_t h = frame(0x7u);
    TEST_ASSERT_TRUE(epac_txq_push(&q, EPAC_TXQ_HIGH, &h));
    fake_hal.can_tx_budget = -1;
    (void)epac_txq_flush(&q);
    /* wrap the rings several times */
    for (uint32_t round = 0; round < 5u; round++) {
        for (uint32_t i = 0; i < 10u; i++) {
            const epac_can_frame_t f = frame(round * 16u + i);
            TEST_ASSERT_TRUE(epac_txq_push(&q, EPAC_TXQ_LOW, &f));
        }
        TEST_ASSERT_EQUAL_UINT32(10u, epac_txq_flush(&q));
        check_invariant();
    }
    TEST_ASSERT_EQUAL_UINT32(0u, q.overflow);
    TEST_ASSERT_EQUAL_HEX32(4u * 16u + 9u, fake_hal.can_tx[fake_hal.can_tx_count - 1u].id);
}

/* A HAL busy for one send (it would take the next): the flush stops at the
 * refused high frame, so no low frame overtakes it; the next flush sends
 * both in order. */
void test_a_refused_high_frame_holds_the_low_level(void)
{
    const epac_can_frame_t hi = frame(0x31u);
    const epac_can_frame_t lo = frame(0x41u);
    TEST_ASSERT_TRUE(epac_txq_push(&q, EPAC_TXQ_HIGH, &hi));
    TEST_ASSERT_TRUE(epac_txq_push(&q, EPAC_TXQ_LOW, &lo));
    fake_hal.can_tx_refuse = 1u;
    TEST_ASSERT_EQUAL_UINT32(0u, epac_txq_flush(&q));
    TEST_ASSERT_EQUAL_UINT32(0u, fake_hal.can_tx_count);
    TEST_ASSERT_EQUAL_UINT32(1u, epac_txq_pending(&q, EPAC_TXQ_HIGH));
    TEST_ASSERT_EQUAL_UINT32(1u, epac_txq_pending(&q, EPAC_TXQ_LOW));
    check_invariant();
    TEST_ASSERT_EQUAL_UINT32(2u, epac_txq_flush(&q));
    TEST_ASSERT_EQUAL_HEX32(0x31u, fake_hal.can_tx[0].id);
    TEST_ASSERT_EQUAL_HEX32(0x41u, fake_hal.can_tx[1].id);
    check_invariant();
}

#define TXQ_C "firmware/src/epac_txq.c"

void test_programmer_bugs_assert(void)
{
    const epac_can_frame_t f = frame(1u);
    EXPECT_EPAC_ASSERT(TXQ_C, epac_txq_init(NULL));
    EXPECT_EPAC_ASSERT(TXQ_C, (void)epac_txq_push(NULL, EPAC_TXQ_HIGH, &f));
    EXPECT_EPAC_ASSERT(TXQ_C, (void)epac_txq_push(&q, EPAC_TXQ_HIGH, NULL));
    EXPECT_EPAC_ASSERT(TXQ_C, (void)epac_txq_push(&q, EPAC_TXQ_LEVELS, &f));
    EXPECT_EPAC_ASSERT(TXQ_C, (void)epac_txq_push(&q, (epac_txq_prio_t)(EPAC_TXQ_LEVELS + 1), &f));
    EXPECT_EPAC_ASSERT(TXQ_C, (void)epac_txq_flush(NULL));
    EXPECT_EPAC_ASSERT(TXQ_C, (void)epac_txq_pending(NULL, EPAC_TXQ_LOW));
    EXPECT_EPAC_ASSERT(TXQ_C, (void)epac_txq_pending(&q, EPAC_TXQ_LEVELS));
    EXPECT_EPAC_ASSERT(TXQ_C, (void)epac_txq_pending(&q, (epac_txq_prio_t)(EPAC_TXQ_LEVELS + 1)));
    /* the parent's queue is untouched by what the children did */
    TEST_ASSERT_EQUAL_UINT32(0u, q.pushed);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_capacity_is_exactly_16_per_level);
    RUN_TEST(test_overflow_drops_the_new_frame_and_keeps_order);
    RUN_TEST(test_high_level_first);
    RUN_TEST(test_status_level_is_never_displaced_by_answers);
    RUN_TEST(test_busy_hal_keeps_order_and_resumes);
    RUN_TEST(test_levels_are_independent);
    RUN_TEST(test_programmer_bugs_assert);
    RUN_TEST(test_a_refused_high_frame_holds_the_low_level);
    return UNITY_END();
}
