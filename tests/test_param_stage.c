/*
 * test_param_stage.c - the staged set of an atomic parameter set
 * (firmware/src/epac_param_stage.c): begin, put (a re-staged id replaces
 * its value), close with each reason and its counter, staleness on the
 * wrapping clock, a full stage, and the programmer bugs that assert.  The
 * stage's invariants (epac_param_stage.h: count within its capacity, 0
 * while closed, distinct ids) are checked after every step.
 */
#include "unity.h"

#include <stdint.h>
#include <string.h>

#include "epac/epac_param_stage.h"
#include "expect_assert.h"

void setUp(void);
void tearDown(void);
void test_begin_put_close(void);
void test_restaged_id_replaces_its_value(void);
void test_frames_without_a_stage(void);
void test_second_begin_keeps_the_open_stage(void);
void test_every_close_reason_counted(void);
void test_stale_on_the_wrapping_clock(void);
void test_full_stage_refuses_a_new_id(void);
void test_programmer_bugs_assert(void);

static epac_param_stage_t st;

/* The invariants, after every step. */
static void check(void)
{
    TEST_ASSERT_TRUE(st.count <= EPAC_PARAM_STAGE_MAX);
    if (!st.open) {
        TEST_ASSERT_EQUAL_UINT32(0u, st.count);
    }
    for (uint32_t i = 0u; i < st.count; i++) {
        for (uint32_t j = i + 1u; j < st.count; j++) {
            TEST_ASSERT_TRUE(st.entries[i].id != st.entries[j].id);
        }
    }
}

void setUp(void)
{
    memset(&st, 0xA5, sizeof(st));   /* init must not rely on zeroed storage */
    epac_param_stage_init(&st);
    check();
}

void tearDown(void)
{
}

void test_begin_put_close(void)
{
    TEST_ASSERT_FALSE(st.open);
    TEST_ASSERT_EQUAL_INT(EPAC_STAGE_END_NEVER, st.last_end);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_stage_begin(&st, 100u));
    check();
    TEST_ASSERT_TRUE(st.open);
    TEST_ASSERT_EQUAL_UINT32(0u, st.count);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_stage_put(&st, EPAC_PARAM_GAMMA, 0.004f, 200u));
    check();
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_stage_put(&st, EPAC_PARAM_MASS, 2.0f, 300u));
    check();
    TEST_ASSERT_EQUAL_UINT32(2u, st.count);
    TEST_ASSERT_EQUAL_UINT16(EPAC_PARAM_GAMMA, st.entries[0].id);   /* staging order */
    TEST_ASSERT_EQUAL_UINT16(EPAC_PARAM_MASS, st.entries[1].id);
    TEST_ASSERT_EQUAL_UINT32(300u, st.touched_us);
    epac_param_stage_close(&st, EPAC_STAGE_END_COMMITTED);
    check();
    TEST_ASSERT_FALSE(st.open);
    TEST_ASSERT_EQUAL_INT(EPAC_STAGE_END_COMMITTED, st.last_end);
    TEST_ASSERT_EQUAL_UINT32(1u, st.counters.begins);
    TEST_ASSERT_EQUAL_UINT32(2u, st.counters.puts);
}

void test_restaged_id_replaces_its_value(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_stage_begin(&st, 0u));
    for (int i = 0; i < 100; i++) {   /* more puts than there are parameters */
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_stage_put(&st, EPAC_PARAM_K, (float)i, 0u));
        check();
    }
    TEST_ASSERT_EQUAL_UINT32(1u, st.count);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 99.0f, st.entries[0].value);
    TEST_ASSERT_EQUAL_UINT32(100u, st.counters.puts);
}

void test_frames_without_a_stage(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NO_STAGE, epac_param_stage_put(&st, EPAC_PARAM_K, 1.0f, 0u));
    check();
    epac_param_stage_touch(&st, 50u);   /* nothing to touch */
    epac_param_stage_close(&st, EPAC_STAGE_END_ABORTED);   /* nothing to close */
    check();
    TEST_ASSERT_EQUAL_INT(EPAC_STAGE_END_NEVER, st.last_end);
    TEST_ASSERT_EQUAL_UINT32(0u, st.counters.aborts);
    TEST_ASSERT_EQUAL_UINT32(0u, st.counters.puts);
}

void test_second_begin_keeps_the_open_stage(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_stage_begin(&st, 0u));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_stage_put(&st, EPAC_PARAM_K, 50.0f, 10u));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_STAGE_OPEN, epac_param_stage_begin(&st, 20u));
    check();
    TEST_ASSERT_EQUAL_UINT32(1u, st.count);
    TEST_ASSERT_EQUAL_UINT32(10u, st.touched_us);
    TEST_ASSERT_EQUAL_UINT32(1u, st.counters.begins);
}

void test_every_close_reason_counted(void)
{
    static const epac_stage_end_t ends[] = {EPAC_STAGE_END_ABORTED, EPAC_STAGE_END_EXPIRED,
                                            EPAC_STAGE_END_STATE, EPAC_STAGE_END_COMMITTED};
    for (size_t i = 0; i < sizeof(ends) / sizeof(ends[0]); i++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_stage_begin(&st, 0u));
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_stage_put(&st, EPAC_PARAM_FC, 40.0f, 0u));
        epac_param_stage_close(&st, ends[i]);
        check();
        TEST_ASSERT_EQUAL_INT(ends[i], st.last_end);
        /* a second close of the closed stage keeps the first reason */
        epac_param_stage_close(&st, EPAC_STAGE_END_ABORTED);
        TEST_ASSERT_EQUAL_INT(ends[i], st.last_end);
    }
    TEST_ASSERT_EQUAL_UINT32(1u, st.counters.aborts);
    TEST_ASSERT_EQUAL_UINT32(1u, st.counters.expiries);
    TEST_ASSERT_EQUAL_UINT32(1u, st.counters.state_discards);
    TEST_ASSERT_EQUAL_UINT32(4u, st.counters.begins);
    /* the reasons are the protocol's constraint codes */
    TEST_ASSERT_EQUAL_INT(EPAC_CONSTRAINT_STAGE_EXPIRED, (int)EPAC_STAGE_END_EXPIRED);
    TEST_ASSERT_EQUAL_INT(EPAC_CONSTRAINT_STAGE_NEVER, (int)EPAC_STAGE_END_NEVER);
}

void test_stale_on_the_wrapping_clock(void)
{
    const uint32_t timeout = EPAC_PARAM_STAGE_TIMEOUT_MS * 1000u;
    TEST_ASSERT_FALSE(epac_param_stage_is_stale(&st, 0u, timeout));   /* closed */
    const uint32_t t0 = 0xFFFFFF00u;   /* the clock wraps during the stage */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_stage_begin(&st, t0));
    TEST_ASSERT_FALSE(epac_param_stage_is_stale(&st, t0 + timeout - 1u, timeout));
    TEST_ASSERT_TRUE(epac_param_stage_is_stale(&st, t0 + timeout, timeout));
    /* a put restarts the idle time */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_stage_put(&st, EPAC_PARAM_K, 50.0f, t0 + 1000u));
    TEST_ASSERT_FALSE(epac_param_stage_is_stale(&st, t0 + timeout, timeout));
    epac_param_stage_touch(&st, t0 + 2000u);
    TEST_ASSERT_FALSE(epac_param_stage_is_stale(&st, t0 + 1999u + timeout, timeout));
    TEST_ASSERT_TRUE(epac_param_stage_is_stale(&st, t0 + 2000u + timeout, timeout));
    /* a stamp ahead of now is no idle time */
    TEST_ASSERT_FALSE(epac_param_stage_is_stale(&st, t0 + 1000u, timeout));
    check();
}

void test_full_stage_refuses_a_new_id(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_stage_begin(&st, 0u));
    for (uint32_t i = 0u; i < EPAC_PARAM_STAGE_MAX; i++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK,
                              epac_param_stage_put(&st, (epac_param_id_t)(100u + i), 1.0f, 0u));
        check();
    }
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_BUSY, epac_param_stage_put(&st, EPAC_PARAM_K, 1.0f, 0u));
    check();
    TEST_ASSERT_EQUAL_UINT32(EPAC_PARAM_STAGE_MAX, st.count);
    /* a staged id still takes a new value */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_stage_put(&st, (epac_param_id_t)100u, 2.0f, 0u));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 2.0f, st.entries[0].value);
    /* every writable parameter fits: the capacity is every id there is */
    TEST_ASSERT_TRUE(EPAC_PARAM_STAGE_MAX >= (uint32_t)(EPAC_PARAM_COUNT - 1) +
                                                 (uint32_t)(EPAC_PARAM_DRIVE_END -
                                                            EPAC_PARAM_DRIVE_FIRST));
}

void test_programmer_bugs_assert(void)
{
    EXPECT_EPAC_ASSERT("firmware/src/epac_param_stage.c", epac_param_stage_init(NULL));
    EXPECT_EPAC_ASSERT("firmware/src/epac_param_stage.c", (void)epac_param_stage_begin(NULL, 0u));
    EXPECT_EPAC_ASSERT("firmware/src/epac_param_stage.c",
                       (void)epac_param_stage_put(NULL, EPAC_PARAM_K, 1.0f, 0u));
    EXPECT_EPAC_ASSERT("firmware/src/epac_param_stage.c",
                       epac_param_stage_close(NULL, EPAC_STAGE_END_ABORTED));
    st.count = EPAC_PARAM_STAGE_MAX + 1u;   /* a corrupted instance */
    EXPECT_EPAC_ASSERT("firmware/src/epac_param_stage.c",
                       (void)epac_param_stage_put(&st, EPAC_PARAM_K, 1.0f, 0u));
    st.count = 0u;
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_begin_put_close);
    RUN_TEST(test_restaged_id_replaces_its_value);
    RUN_TEST(test_frames_without_a_stage);
    RUN_TEST(test_second_begin_keeps_the_open_stage);
    RUN_TEST(test_every_close_reason_counted);
    RUN_TEST(test_stale_on_the_wrapping_clock);
    RUN_TEST(test_full_stage_refuses_a_new_id);
    RUN_TEST(test_programmer_bugs_assert);
    return UNITY_END();
}
