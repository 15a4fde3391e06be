/*
 * test_param_record.c - settings <-> parameter record
 * (firmware/src/epac_param_record.c): what a record holds (every parameter,
 * or the writable ones, in id order, the values bit for bit), round trips,
 * and every refusal of a load (no record, a damaged one, an unknown,
 * read-only, repeated or out-of-range parameter, a whole that fails
 * validation), each naming the parameter.
 */
#include "unity.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "epac/epac_param_record.h"
#include "epac/epac_pstore.h"
#include "expect_assert.h"

#define TOL_EXACT 0.0f   /* values come back bit for bit */

void setUp(void);
void tearDown(void);
void test_record_holds_every_parameter_in_id_order(void);
void test_writable_only_leaves_out_the_ports_parameters(void);
void test_round_trip(void);
void test_write_refusals(void);
void test_apply_refusals_name_the_parameter(void);
void test_apply_entries_does_not_validate(void);
void test_every_parameter_twice_is_refused(void);
void test_programmer_bugs_assert(void);

static epac_settings_t s;
static uint8_t rec[EPAC_PARAM_RECORD_MAX_BYTES];

void setUp(void)
{
    epac_settings_default(&s);
}

void tearDown(void)
{
}

/* A record of the given entries (seq 3). */
static size_t make(const epac_pstore_entry_t *e, size_t n)
{
    size_t len = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(rec, sizeof(rec), 3u, e, n, &len));
    return len;
}

void test_record_holds_every_parameter_in_id_order(void)
{
    size_t len = 0u;
    size_t count = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_record_write(&s, false, 42u, rec, sizeof(rec),
                                                           &len, &count));
    TEST_ASSERT_EQUAL_UINT32((uint32_t)EPAC_PARAM_RECORD_MAX_PARAMS, (uint32_t)count);
    TEST_ASSERT_EQUAL_UINT32(43u, (uint32_t)count);   /* 30 compensator + 13 drive */
    TEST_ASSERT_EQUAL_UINT32((uint32_t)EPAC_PARAM_RECORD_MAX_BYTES, (uint32_t)len);
    uint32_t seq = 0u;
    size_t n = 0u;
    size_t used = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_check(rec, len, &seq, &n, &used));
    TEST_ASSERT_EQUAL_UINT32(42u, seq);
    int prev = 0;
    for (size_t i = 0; i < n; i++) {
        epac_pstore_entry_t e;
        epac_pstore_get_entry(rec, i, &e);
        TEST_ASSERT_GREATER_THAN_INT(prev, (int)e.id);
        prev = (int)e.id;
        float v = NAN;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_settings_get(&s, (epac_param_id_t)e.id, &v));
        TEST_ASSERT_EQUAL_MEMORY(&v, &e.value, sizeof(v));
    }
}

void test_writable_only_leaves_out_the_ports_parameters(void)
{
    size_t len = 0u;
    size_t count = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_record_write(&s, true, 1u, rec, sizeof(rec),
                                                           &len, &count));
    TEST_ASSERT_EQUAL_UINT32(41u, (uint32_t)count);   /* all but dt and node_id */
    for (size_t i = 0; i < count; i++) {
        epac_pstore_entry_t e;
        epac_pstore_get_entry(rec, i, &e);
        const epac_param_info_t *info = epac_param_info((epac_param_id_t)e.id);
        TEST_ASSERT_NOT_NULL(info);
        TEST_ASSERT_TRUE((info->flags & EPAC_PF_READ_ONLY) == 0u);
    }
}

void test_round_trip(void)
{
    epac_settings_t a;
    epac_settings_default(&a);
    a.comp.gains.k_per_s = 50.0f;
    a.comp.mode = EPAC_MODE_VISCOUS;
    a.comp.force_max_n = 0.0f;
    a.drive.watchdog_ms = 250u;
    a.drive.telemetry_hz = 12.5f;
    a.comp.dt_s = 0.002f;
    a.drive.node_id = 9u;
    size_t len = 0u;
    size_t count = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_record_write(&a, false, 5u, rec, sizeof(rec),
                                                           &len, &count));
    uint32_t seq = 0u;
    size_t n = 0u;
    epac_param_id_t bad = EPAC_PARAM_MASS;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_record_apply(&s, rec, len, true, &seq, &n, &bad));
    TEST_ASSERT_EQUAL_UINT32(5u, seq);
    TEST_ASSERT_EQUAL_UINT32((uint32_t)count, (uint32_t)n);
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_NONE, bad);
    for (int id = 1; id < (int)EPAC_PARAM_DRIVE_END; id++) {
        float va = 0.0f;
        float vs = 0.0f;
        if (epac_settings_get(&a, (epac_param_id_t)id, &va) == EPAC_OK) {
            TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_settings_get(&s, (epac_param_id_t)id, &vs));
            TEST_ASSERT_EQUAL_MEMORY(&va, &vs, sizeof(va));
        }
    }
    /* a partial record changes only what it names */
    epac_settings_default(&s);
    const epac_pstore_entry_t one[1] = {{EPAC_PARAM_GAMMA, 0.5f}};
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_record_apply(&s, rec, make(one, 1u), false, NULL,
                                                           NULL, &bad));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.5f, s.comp.gains.gamma);
    epac_settings_t d;
    epac_settings_default(&d);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, d.comp.gains.k_per_s, s.comp.gains.k_per_s);
}

void test_write_refusals(void)
{
    size_t len = 1u;
    size_t count = 1u;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_param_record_write(&s, false, 1u, rec,
                                                                  EPAC_PARAM_RECORD_MAX_BYTES - 1u,
                                                                  &len, &count));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)len);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)count);
    s.comp.gains.k_per_s = NAN;   /* never validated: never stored */
    count = 1u;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_FINITE, epac_param_record_write(&s, false, 1u, rec,
                                                                       sizeof(rec), &len, &count));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)len);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)count);
}

void test_apply_refusals_name_the_parameter(void)
{
    static const struct {
        const char *what;
        epac_pstore_entry_t e[2];
        epac_status_t want;
        epac_param_id_t bad;
    } cases[] = {
        {"unknown id", {{EPAC_PARAM_K, 50.0f}, {(uint16_t)EPAC_PARAM_COUNT, 1.0f}}, EPAC_ERR_UNKNOWN_PARAM, EPAC_PARAM_COUNT},
        {"id beyond 8 bits", {{EPAC_PARAM_K, 50.0f}, {300u, 1.0f}}, EPAC_ERR_UNKNOWN_PARAM, EPAC_PARAM_NONE},
        {"id 256, the first beyond", {{EPAC_PARAM_K, 50.0f}, {(uint16_t)EPAC_PARAM_ID_LIMIT, 1.0f}}, EPAC_ERR_UNKNOWN_PARAM, EPAC_PARAM_NONE},
        {"read-only dt", {{EPAC_PARAM_DT, 0.002f}, {EPAC_PARAM_K, 50.0f}}, EPAC_ERR_READ_ONLY, EPAC_PARAM_DT},
        {"twice", {{EPAC_PARAM_WATCHDOG_MS, 50.0f}, {EPAC_PARAM_WATCHDOG_MS, 60.0f}}, EPAC_ERR_RANGE, EPAC_PARAM_WATCHDOG_MS},
        {"out of range", {{EPAC_PARAM_K, 50.0f}, {EPAC_PARAM_KBA, 1.0f}}, EPAC_ERR_RANGE, EPAC_PARAM_KBA},
        {"not whole", {{EPAC_PARAM_HEARTBEAT_MS, 20.5f}, {EPAC_PARAM_K, 50.0f}}, EPAC_ERR_RANGE, EPAC_PARAM_HEARTBEAT_MS},
        {"unstable", {{EPAC_PARAM_K, 50.0f}, {EPAC_PARAM_L2, 2.0f}}, EPAC_ERR_UNSTABLE, EPAC_PARAM_L2},
        {"order", {{EPAC_PARAM_FC, 300.0f}, {EPAC_PARAM_K, 50.0f}}, EPAC_ERR_ORDER, EPAC_PARAM_FS},
        {"telemetry above the control rate", {{EPAC_PARAM_TELEMETRY_HZ, 2000.0f}, {EPAC_PARAM_K, 50.0f}}, EPAC_ERR_RANGE, EPAC_PARAM_TELEMETRY_HZ},
    };
    for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        epac_settings_default(&s);
        const size_t len = make(cases[i].e, 2u);
        epac_param_id_t bad = EPAC_PARAM_MASS;
        TEST_ASSERT_EQUAL_INT_MESSAGE(cases[i].want,
                                      epac_param_record_apply(&s, rec, len, false, NULL, NULL, &bad),
                                      cases[i].what);
        TEST_ASSERT_EQUAL_INT_MESSAGE(cases[i].bad, bad, cases[i].what);
    }
    /* read-only ones are fine where the caller allows them (the PIL's SETUP) */
    epac_settings_default(&s);
    const epac_pstore_entry_t dt[1] = {{EPAC_PARAM_DT, 0.002f}};
    epac_param_id_t bad = EPAC_PARAM_MASS;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_record_apply(&s, rec, make(dt, 1u), true, NULL, NULL, &bad));
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 0.002f, s.comp.dt_s);
    /* no record, a damaged one */
    memset(rec, 0xFF, sizeof(rec));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_EMPTY, epac_param_record_apply(&s, rec, sizeof(rec), false, NULL, NULL, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_EMPTY, epac_param_record_apply(&s, rec, 0u, false, NULL, NULL, &bad));
    const size_t len = make(dt, 1u);
    rec[len - 1u] ^= 0x80u;
    bad = EPAC_PARAM_MASS;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, epac_param_record_apply(&s, rec, len, true, NULL, NULL, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_NONE, bad);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, epac_param_record_apply(&s, rec, len - 4u, true, NULL, NULL, &bad));
}

void test_apply_entries_does_not_validate(void)
{
    const epac_pstore_entry_t e[1] = {{EPAC_PARAM_L2, 2.0f}};
    const size_t len = make(e, 1u);
    epac_param_id_t bad = EPAC_PARAM_MASS;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_record_apply_entries(&s, rec, len, false, NULL,
                                                                   NULL, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_NONE, bad);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 2.0f, s.comp.gains.l2);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_UNSTABLE, epac_settings_validate(&s, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_L2, bad);
}

/* Every parameter of the table, the compensator's and the drive's, is
 * refused when a record holds it twice, and named; once, next to every
 * other, it is taken (the record of every parameter loads). */
void test_every_parameter_twice_is_refused(void)
{
    uint32_t tried = 0u;
    for (int i = 1; i < (int)EPAC_PARAM_ID_LIMIT; i++) {
        const epac_param_id_t id = (epac_param_id_t)i;
        if (epac_param_info(id) == NULL) {
            continue;
        }
        epac_settings_default(&s);
        float v = 0.0f;
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_settings_get(&s, id, &v));
        const epac_pstore_entry_t e[2] = {{(uint16_t)id, v}, {(uint16_t)id, v}};
        const size_t len = make(e, 2u);
        epac_param_id_t bad = EPAC_PARAM_NONE;
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_param_record_apply_entries(&s, rec, len, true, NULL,
                                                                              NULL, &bad));
        TEST_ASSERT_EQUAL_INT(id, bad);
        tried++;
    }
    TEST_ASSERT_EQUAL_UINT32((uint32_t)(EPAC_PARAM_COUNT - 1) +
                             (uint32_t)(EPAC_PARAM_DRIVE_END - EPAC_PARAM_DRIVE_FIRST), tried);
    epac_settings_default(&s);
    size_t len = 0u;
    size_t count = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_record_write(&s, false, 1u, rec, sizeof(rec), &len, &count));
    TEST_ASSERT_EQUAL_UINT32(tried, (uint32_t)count);
    epac_param_id_t bad = EPAC_PARAM_MASS;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_record_apply_entries(&s, rec, len, true, NULL, NULL, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_NONE, bad);
}

#define PARAM_RECORD_C "firmware/src/epac_param_record.c"
void test_programmer_bugs_assert(void)
{
    size_t len = 0u;
    size_t count = 0u;
    epac_param_id_t bad = EPAC_PARAM_NONE;
    EXPECT_EPAC_ASSERT(PARAM_RECORD_C, (void)epac_param_record_write(NULL, false, 1u, rec, sizeof(rec), &len, &count));
    EXPECT_EPAC_ASSERT(PARAM_RECORD_C, (void)epac_param_record_write(&s, false, 1u, NULL, sizeof(rec), &len, &count));
    EXPECT_EPAC_ASSERT(PARAM_RECORD_C, (void)epac_param_record_write(&s, false, 1u, rec, sizeof(rec), NULL, &count));
    EXPECT_EPAC_ASSERT(PARAM_RECORD_C, (void)epac_param_record_write(&s, false, 1u, rec, sizeof(rec), &len, NULL));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_record_write(&s, false, 1u, rec, sizeof(rec), &len, &count));
    EXPECT_EPAC_ASSERT(PARAM_RECORD_C, (void)epac_param_record_apply_entries(NULL, rec, len, true, NULL, NULL, &bad));
    EXPECT_EPAC_ASSERT(PARAM_RECORD_C, (void)epac_param_record_apply_entries(&s, NULL, len, true, NULL, NULL, &bad));
    EXPECT_EPAC_ASSERT(PARAM_RECORD_C, (void)epac_param_record_apply_entries(&s, rec, len, true, NULL, NULL, NULL));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_param_record_apply_entries(&s, rec, len, true, NULL, NULL, &bad));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_record_holds_every_parameter_in_id_order);
    RUN_TEST(test_writable_only_leaves_out_the_ports_parameters);
    RUN_TEST(test_round_trip);
    RUN_TEST(test_write_refusals);
    RUN_TEST(test_apply_refusals_name_the_parameter);
    RUN_TEST(test_apply_entries_does_not_validate);
    RUN_TEST(test_every_parameter_twice_is_refused);
    RUN_TEST(test_programmer_bugs_assert);
    return UNITY_END();
}
