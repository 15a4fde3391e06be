/*
 * test_param_table.c - the one parameter table (firmware/src/
 * epac_param_table.c): every drive setting's one range, checked the same by
 * epac_settings_set (the CLI, ParamWrite) and epac_drive_config_validate
 * (init); the names; the table's ids against the ParamId choices of the DBC
 * (through the generated codec), so the protocol and the firmware cannot
 * drift apart.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "unity.h"
#include "expect_assert.h"
#include "epac/epac_drive.h"
#include "epac/epac_params.h"
#include "epac/epac_protocol.h"
#include "epac_can.h"
#include "epac_can_limits.h"
#include "epac/epac_config.h"
#include "fake_hal.h"

void setUp(void);
void tearDown(void);
void test_drive_defaults(void);
void test_drive_setting_ranges(void);
void test_node_id_63_is_the_broadcast_and_refused(void);
void test_telemetry_rate_against_the_period(void);
void test_tiny_telemetry_rates_refused_everywhere(void);
void test_settings_get_set_roundtrip(void);
void test_names_unique_and_findable(void);
void test_ids_match_the_dbc(void);
void test_in_range_flags(void);
void test_programmer_bugs_assert(void);
void test_every_range_at_both_ends(void);
void test_units_as_documented(void);

static epac_settings_t s;

void setUp(void)
{
    fake_hal_reset();
    epac_settings_default(&s);
}

void tearDown(void)
{
}

void test_drive_defaults(void)
{
    TEST_ASSERT_EQUAL_UINT8(1u, s.drive.node_id);
    TEST_ASSERT_EQUAL_UINT32(100u, s.drive.watchdog_ms);
    TEST_ASSERT_EQUAL_UINT32(100u, s.drive.heartbeat_ms);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 100.0f, s.drive.telemetry_hz);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_settings_validate(&s, NULL));
}

typedef struct {
    epac_param_id_t id;
    float value;
    bool ok;
} case_t;

/* Each value through both doors: set (single value) and validate (init). */
void test_drive_setting_ranges(void)
{
    static const case_t cases[] = {
        {EPAC_PARAM_WATCHDOG_MS, 0.0f, true},        /* off */
        {EPAC_PARAM_WATCHDOG_MS, 1.0f, true},
        {EPAC_PARAM_WATCHDOG_MS, 60000.0f, true},
        {EPAC_PARAM_WATCHDOG_MS, 60001.0f, false},
        {EPAC_PARAM_WATCHDOG_MS, 12.5f, false},      /* whole ms only */
        {EPAC_PARAM_WATCHDOG_MS, -1.0f, false},
        {EPAC_PARAM_HEARTBEAT_MS, 10.0f, true},
        {EPAC_PARAM_HEARTBEAT_MS, 10000.0f, true},
        {EPAC_PARAM_HEARTBEAT_MS, 9.0f, false},
        {EPAC_PARAM_HEARTBEAT_MS, 5.0f, false},
        {EPAC_PARAM_HEARTBEAT_MS, 0.0f, false},      /* no "off" for the heartbeat */
        {EPAC_PARAM_HEARTBEAT_MS, 10001.0f, false},
        {EPAC_PARAM_TELEMETRY_HZ, 0.0f, true},       /* off */
        {EPAC_PARAM_TELEMETRY_HZ, 0.01f, true},
        {EPAC_PARAM_TELEMETRY_HZ, 1000.0f, true},
        {EPAC_PARAM_TELEMETRY_HZ, 0.009f, false},
        {EPAC_PARAM_TELEMETRY_HZ, -1.0f, false},
        {EPAC_PARAM_NODE_ID, 1.0f, true},
        {EPAC_PARAM_NODE_ID, 62.0f, true},
        {EPAC_PARAM_NODE_ID, 0.0f, false},
        {EPAC_PARAM_NODE_ID, 63.0f, false},
        {EPAC_PARAM_NODE_ID, 2.5f, false},
    };
    for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        const epac_param_info_t *info = epac_param_info(cases[i].id);
        TEST_ASSERT_NOT_NULL(info);
        epac_settings_default(&s);
        const epac_status_t set = epac_settings_set(&s, cases[i].id, cases[i].value);
        TEST_ASSERT_EQUAL_INT_MESSAGE(cases[i].ok ? EPAC_OK : EPAC_ERR_RANGE, set, info->name);
        TEST_ASSERT_TRUE_MESSAGE(epac_param_in_range(info, cases[i].value) == cases[i].ok,
                                 info->name);
        /* the same value placed straight in the struct: init says the same */
        epac_settings_default(&s);
        switch (cases[i].id) {
        case EPAC_PARAM_WATCHDOG_MS:  s.drive.watchdog_ms = (uint32_t)fmaxf(cases[i].value, 0.0f); break;
        case EPAC_PARAM_HEARTBEAT_MS: s.drive.heartbeat_ms = (uint32_t)cases[i].value; break;
        case EPAC_PARAM_TELEMETRY_HZ: s.drive.telemetry_hz = cases[i].value; break;
        case EPAC_PARAM_NODE_ID:      s.drive.node_id = (uint8_t)cases[i].value; break;
        default: break;
        }
        const bool representable = cases[i].value == floorf(cases[i].value) &&
                                   cases[i].value >= 0.0f;
        if (cases[i].id == EPAC_PARAM_TELEMETRY_HZ || representable) {
            epac_param_id_t bad = EPAC_PARAM_NONE;
            const epac_status_t st = epac_settings_validate(&s, &bad);
            TEST_ASSERT_EQUAL_INT_MESSAGE(cases[i].ok ? EPAC_OK : EPAC_ERR_RANGE, st, info->name);
            if (!cases[i].ok) {
                TEST_ASSERT_EQUAL_INT_MESSAGE(cases[i].id, bad, info->name);
            }
        }
    }
}

/* 63 is every node's broadcast address: a drive must not take it as its own. */
void test_node_id_63_is_the_broadcast_and_refused(void)
{
    epac_drive_t d;
    s.drive.node_id = 63u;
    epac_param_id_t bad = EPAC_PARAM_NONE;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_drive_init(&d, &s.comp, &s.drive, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_NODE_ID, bad);
    s.drive.node_id = 62u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_init(&d, &s.comp, &s.drive, &bad));
    TEST_ASSERT_EQUAL_UINT32(EPAC_NODE_BROADCAST, 63u);
}

/* At most one sample per control period: 1 kHz at 1 kHz is fine, more not. */
void test_telemetry_rate_against_the_period(void)
{
    s.drive.telemetry_hz = 1000.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_config_validate(&s.drive, 1e-3f, NULL));
    s.drive.telemetry_hz = 1001.0f;
    epac_param_id_t bad = EPAC_PARAM_NONE;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_drive_config_validate(&s.drive, 1e-3f, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_TELEMETRY_HZ, bad);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_config_validate(&s.drive, 1e-4f, NULL));
}

/* Rates whose tick count would not fit 32 bits (or be inf). */
void test_tiny_telemetry_rates_refused_everywhere(void)
{
    const float tiny[] = {1.0e-40f, 2.0e-7f, 1.0e-9f, 1.0e-3f};
    for (size_t i = 0; i < sizeof(tiny) / sizeof(tiny[0]); i++) {
        epac_settings_default(&s);
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_settings_set(&s, EPAC_PARAM_TELEMETRY_HZ, tiny[i]));
        s.drive.telemetry_hz = tiny[i];
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_settings_validate(&s, NULL));
    }
    s.drive.telemetry_hz = NAN;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_FINITE, epac_settings_validate(&s, NULL));
}

void test_settings_get_set_roundtrip(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_settings_set(&s, EPAC_PARAM_WATCHDOG_MS, 250.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_settings_set(&s, EPAC_PARAM_HEARTBEAT_MS, 20.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_settings_set(&s, EPAC_PARAM_TELEMETRY_HZ, 12.5f));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_settings_set(&s, EPAC_PARAM_NODE_ID, 7.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_settings_set(&s, EPAC_PARAM_SIGMA0, 120.0f));
    float v = 0.0f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_settings_get(&s, EPAC_PARAM_WATCHDOG_MS, &v));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 250.0f, v);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_settings_get(&s, EPAC_PARAM_HEARTBEAT_MS, &v));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 20.0f, v);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_settings_get(&s, EPAC_PARAM_TELEMETRY_HZ, &v));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 12.5f, v);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_settings_get(&s, EPAC_PARAM_NODE_ID, &v));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 7.0f, v);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_settings_get(&s, EPAC_PARAM_SIGMA0, &v));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 120.0f, v);
    TEST_ASSERT_EQUAL_UINT32(250u, s.drive.watchdog_ms);
    TEST_ASSERT_EQUAL_UINT8(7u, s.drive.node_id);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_UNKNOWN_PARAM, epac_settings_get(&s, (epac_param_id_t)31, &v));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_UNKNOWN_PARAM, epac_settings_get(&s, EPAC_PARAM_DRIVE_END, &v));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_UNKNOWN_PARAM, epac_settings_set(&s, (epac_param_id_t)99, 1.0f));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_FINITE, epac_settings_set(&s, EPAC_PARAM_WATCHDOG_MS, NAN));
}

void test_names_unique_and_findable(void)
{
    int count = 0;
    for (int i = 1; i < (int)EPAC_PARAM_ID_LIMIT; i++) {
        const epac_param_info_t *a = epac_param_info((epac_param_id_t)i);
        if (a == NULL) {
            continue;
        }
        count++;
        TEST_ASSERT_EQUAL_INT(i, (int)a->id);
        TEST_ASSERT_EQUAL_INT(i, (int)epac_param_find(a->name));
        TEST_ASSERT_TRUE(a->min <= a->max);
        TEST_ASSERT_TRUE(strlen(a->doc) > 0u && strlen(a->unit) > 0u);
        TEST_ASSERT_TRUE(((a->flags & EPAC_PF_DRIVE) != 0u) == (i >= (int)EPAC_PARAM_DRIVE_FIRST));
    }
    TEST_ASSERT_EQUAL_INT((int)EPAC_PARAM_COUNT - 1 +
                          (int)(EPAC_PARAM_DRIVE_END - EPAC_PARAM_DRIVE_FIRST), count);
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_NONE, epac_param_find("no_such"));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_NONE, epac_param_find(NULL));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_TELEMETRY_HZ, epac_param_find("telemetry_hz"));
}

/* The ParamId choices of firmware/protocol/epac.dbc (cantools' codec makes
 * them constants) are exactly the table's ids and names. */
void test_ids_match_the_dbc(void)
{
#define SAME(NAME, ID, STR)                                                   \
    do {                                                                      \
        TEST_ASSERT_EQUAL_INT(ID, EPAC_CAN_PARAM_WRITE_PARAM_ID_##NAME##_CHOICE); \
        TEST_ASSERT_EQUAL_STRING(STR, epac_param_info(ID)->name);             \
    } while (0)
    SAME(M, EPAC_PARAM_MASS, "m");
    SAME(SIGMA0, EPAC_PARAM_SIGMA0, "sigma0");
    SAME(SIGMA1, EPAC_PARAM_SIGMA1, "sigma1");
    SAME(SIGMA2, EPAC_PARAM_SIGMA2, "sigma2");
    SAME(FC, EPAC_PARAM_FC, "fc");
    SAME(FS, EPAC_PARAM_FS, "fs");
    SAME(VS, EPAC_PARAM_VS, "vs");
    SAME(KBA, EPAC_PARAM_KBA, "kba");
    SAME(L1, EPAC_PARAM_L1, "l1");
    SAME(L2, EPAC_PARAM_L2, "l2");
    SAME(K, EPAC_PARAM_K, "k");
    SAME(KO, EPAC_PARAM_KO, "ko");
    SAME(GAMMA, EPAC_PARAM_GAMMA, "gamma");
    SAME(ALPHA_HAT0, EPAC_PARAM_ALPHA_HAT0, "alpha_hat0");
    SAME(DT, EPAC_PARAM_DT, "dt");
    SAME(FORCE_MAX, EPAC_PARAM_FORCE_MAX, "force_max");
    SAME(MODE, EPAC_PARAM_MODE, "mode");
    SAME(KO_SIGN, EPAC_PARAM_KO_SIGN, "ko_sign");
    SAME(V_MAX, EPAC_PARAM_V_MAX, "v_max");
    SAME(WATCHDOG_MS, EPAC_PARAM_WATCHDOG_MS, "watchdog_ms");
    SAME(TELEMETRY_HZ, EPAC_PARAM_TELEMETRY_HZ, "telemetry_hz");
    SAME(HEARTBEAT_MS, EPAC_PARAM_HEARTBEAT_MS, "heartbeat_ms");
    SAME(NODE_ID, EPAC_PARAM_NODE_ID, "node_id");
#undef SAME
    /* with v_max off, validation assumes the largest set-point the protocol
     * carries: the same number as the DBC's SetVelocity range */
    TEST_ASSERT_FLOAT_WITHIN(0.0f, EPAC_CAN_SET_VELOCITY_VD_MAX, EPAC_V_UNLIMITED_M_PER_S);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, -EPAC_CAN_SET_VELOCITY_VD_MIN, EPAC_V_UNLIMITED_M_PER_S);
}

void test_in_range_flags(void)
{
    const epac_param_info_t *kba = epac_param_info(EPAC_PARAM_KBA);
    TEST_ASSERT_FALSE(epac_param_in_range(kba, 0.0f));    /* both ends open */
    TEST_ASSERT_FALSE(epac_param_in_range(kba, 1.0f));
    TEST_ASSERT_TRUE(epac_param_in_range(kba, 0.5f));
    const epac_param_info_t *sign = epac_param_info(EPAC_PARAM_KO_SIGN);
    TEST_ASSERT_TRUE(epac_param_in_range(sign, -1.0f));
    TEST_ASSERT_TRUE(epac_param_in_range(sign, 1.0f));
    TEST_ASSERT_FALSE(epac_param_in_range(sign, 0.0f));
    const epac_param_info_t *fmax = epac_param_info(EPAC_PARAM_FORCE_MAX);
    TEST_ASSERT_TRUE(epac_param_in_range(fmax, 0.0f));    /* off */
    TEST_ASSERT_FALSE(epac_param_in_range(fmax, 1.0e-4f));
    TEST_ASSERT_TRUE(epac_param_in_range(fmax, 1.0e-3f));
    TEST_ASSERT_FALSE(epac_param_in_range(fmax, INFINITY));
    const epac_param_info_t *mode = epac_param_info(EPAC_PARAM_MODE);
    TEST_ASSERT_FALSE(epac_param_in_range(mode, 1.5f));
    TEST_ASSERT_FALSE(epac_param_in_range(mode, (float)EPAC_MODE_COUNT));
}

/* The range of every parameter as its description in the table and
 * epac_params.h states it (the CLI, ParamWrite and init all use the table):
 * lo/hi, whether each end is
 * excluded, whole numbers only, 0 = off.  Written out here, not read from the
 * table, so that a changed limit shows. */
typedef struct {
    epac_param_id_t id;
    float lo, hi;
    bool lo_excl, hi_excl, integer, zero_off;
    const char *unit;
} range_doc_t;

static const range_doc_t RANGES[] = {
    {EPAC_PARAM_MASS, 1.0e-3f, 1.0e6f, false, false, false, false, "kg"},
    {EPAC_PARAM_SIGMA0, 1.0e-3f, 1.0e9f, false, false, false, false, "N/m"},
    {EPAC_PARAM_SIGMA1, 1.0e-6f, 1.0e9f, false, false, false, false, "N*s/m"},
    {EPAC_PARAM_SIGMA2, 1.0e-6f, 1.0e9f, false, false, false, false, "N*s/m"},
    {EPAC_PARAM_FC, 1.0e-3f, 1.0e9f, false, false, false, false, "N"},
    {EPAC_PARAM_FS, 0.0f, 1.0e9f, false, false, false, false, "N"},
    {EPAC_PARAM_VS, 1.0e-6f, 1.0e3f, false, false, false, false, "m/s"},
    {EPAC_PARAM_KBA, 0.0f, 1.0f, true, true, false, false, "-"},
    {EPAC_PARAM_L1, -1.0e6f, 1.0e6f, false, false, false, false, "1/s"},
    {EPAC_PARAM_L2, -1.0e6f, 1.0e6f, false, false, false, false, "-"},
    {EPAC_PARAM_K, 0.1f, 1.0e6f, false, false, false, false, "1/s"},
    {EPAC_PARAM_KO, 1.0e-6f, 1.0e6f, false, false, false, false, "-"},
    {EPAC_PARAM_GAMMA, 1.0e-9f, 1.0e9f, false, false, false, false, "s/m^2"},
    {EPAC_PARAM_ALPHA_HAT0, -100.0f, 100.0f, false, false, false, false, "-"},
    {EPAC_PARAM_DT, 1.0e-5f, 0.1f, false, false, false, false, "s"},
    {EPAC_PARAM_FORCE_MAX, 1.0e-3f, 1.0e7f, false, false, false, true, "N"},
    {EPAC_PARAM_MODE, 0.0f, 5.0f, false, false, true, false, "-"},
    {EPAC_PARAM_V_MAX, 1.0e-3f, 1000.0f, false, false, false, true, "m/s"},
    {EPAC_PARAM_ROB_VEL_AVG, 0.0f, 2.0f, false, false, true, false, "-"},
    {EPAC_PARAM_ROB_LO, 1.0e-3f, 1.0e6f, false, false, false, false, "1/s"},
    {EPAC_PARAM_ROB_G_MASS, 0.0f, 1.0e9f, false, false, false, false, "1/(N*m)"},
    {EPAC_PARAM_ROB_G_SIGMA0, 0.0f, 1.0e9f, false, false, false, false, "1/(N*m)"},
    {EPAC_PARAM_ROB_G_FC, 0.0f, 1.0e9f, false, false, false, false, "1/(N*m)"},
    {EPAC_PARAM_ROB_G_SIGMA1, 0.0f, 1.0e9f, false, false, false, false, "1/(N*m)"},
    {EPAC_PARAM_ROB_G_SIGMA2, 0.0f, 1.0e9f, false, false, false, false, "1/(N*m)"},
    {EPAC_PARAM_ROB_P_MIN, 0.0f, 1.0f, true, false, false, false, "-"},
    {EPAC_PARAM_ROB_P_MAX, 1.0f, 1.0e6f, false, false, false, false, "-"},
    {EPAC_PARAM_ROB_V_ON, 0.0f, 1000.0f, false, false, false, false, "m/s"},
    {EPAC_PARAM_KI, 0.0f, 1.0e9f, false, false, false, false, "1/s^2"},
    {EPAC_PARAM_WATCHDOG_MS, 1.0f, 60000.0f, false, false, true, true, "ms"},
    {EPAC_PARAM_TELEMETRY_HZ, 0.01f, 1.0e5f, false, false, false, true, "Hz"},
    {EPAC_PARAM_HEARTBEAT_MS, 10.0f, 10000.0f, false, false, true, false, "ms"},
    {EPAC_PARAM_NODE_ID, 1.0f, 62.0f, false, false, true, false, "-"},
    {EPAC_PARAM_A_MAX, 1.0e-3f, 1.0e6f, false, false, false, true, "m/s^2"},
    {EPAC_PARAM_STOP_CAT, 0.0f, 1.0f, false, false, true, false, "-"},
    {EPAC_PARAM_POS_MIN, -1.0e6f, 1.0e6f, false, false, false, false, "m"},
    {EPAC_PARAM_POS_MAX, -1.0e6f, 1.0e6f, false, false, false, false, "m"},
    {EPAC_PARAM_ENC_RES, 1.0e-9f, 1.0e-2f, false, false, false, false, "m/count"},
    {EPAC_PARAM_AMP_N_PER_V, 1.0e-3f, 1.0e7f, false, false, false, false, "N/V"},
    {EPAC_PARAM_AMP_OFFSET_V, -100.0f, 100.0f, false, false, false, false, "V"},
    {EPAC_PARAM_ENABLE_ACTIVE_HIGH, 0.0f, 1.0f, false, false, true, false, "-"},
};

static void expect_in(epac_param_id_t id, float v, bool in)
{
    char msg[96];
    (void)snprintf(msg, sizeof(msg), "%s = %g", epac_param_info(id)->name, (double)v);
    TEST_ASSERT_TRUE_MESSAGE(epac_param_in_range(epac_param_info(id), v) == in, msg);
}

/* Each end as documented, and a hair beyond it (1e-3 of the end, 1e-3 beyond
 * an end at 0, or 1 for whole numbers); inside a (0, x] range, 0.05 is taken. */
void test_every_range_at_both_ends(void)
{
    for (size_t i = 0; i < sizeof(RANGES) / sizeof(RANGES[0]); i++) {
        const range_doc_t *r = &RANGES[i];
        TEST_ASSERT_NOT_NULL(epac_param_info(r->id));
        const float step_lo = r->integer ? 1.0f : ((r->lo == 0.0f) ? 1.0e-3f : fabsf(r->lo) * 1.0e-3f);
        const float step_hi = r->integer ? 1.0f : fabsf(r->hi) * 1.0e-3f;
        expect_in(r->id, r->lo, !r->lo_excl);
        expect_in(r->id, r->hi, !r->hi_excl);
        expect_in(r->id, r->hi + step_hi, false);
        const float below = r->lo - step_lo;
        if (!(r->zero_off && below == 0.0f)) {
            expect_in(r->id, below, false);
        }
        if (r->lo_excl) {
            expect_in(r->id, r->lo + 0.05f * fminf(r->hi - r->lo, 1.0f), true);
        } else {
            expect_in(r->id, r->lo + step_lo * 0.5f, !r->integer);
        }
        if (r->zero_off) {
            expect_in(r->id, 0.0f, true);
        }
    }
    /* ko_sign: exactly -1 or +1 */
    expect_in(EPAC_PARAM_KO_SIGN, 1.0f, true);
    expect_in(EPAC_PARAM_KO_SIGN, -1.0f, true);
    expect_in(EPAC_PARAM_KO_SIGN, 0.0f, false);
    expect_in(EPAC_PARAM_KO_SIGN, 0.5f, false);
    /* enc_dir likewise */
    expect_in(EPAC_PARAM_ENC_DIR, 1.0f, true);
    expect_in(EPAC_PARAM_ENC_DIR, -1.0f, true);
    expect_in(EPAC_PARAM_ENC_DIR, 0.0f, false);
}

void test_units_as_documented(void)
{
    for (size_t i = 0; i < sizeof(RANGES) / sizeof(RANGES[0]); i++) {
        TEST_ASSERT_EQUAL_STRING(RANGES[i].unit, epac_param_info(RANGES[i].id)->unit);
    }
    TEST_ASSERT_EQUAL_STRING("-", epac_param_info(EPAC_PARAM_KO_SIGN)->unit);
}

#define PTAB_C "firmware/src/epac_param_table.c"

/* Programmer bugs trip EPAC_ASSERT: NULL settings, info or result pointer. */
void test_programmer_bugs_assert(void)
{
    float v = 0.0f;
    EXPECT_EPAC_ASSERT(PTAB_C, epac_drive_config_default(NULL));
    EXPECT_EPAC_ASSERT(PTAB_C, epac_settings_default(NULL));
    EXPECT_EPAC_ASSERT(PTAB_C, (void)epac_param_in_range(NULL, 1.0f));
    EXPECT_EPAC_ASSERT(PTAB_C, (void)epac_settings_get(NULL, EPAC_PARAM_NODE_ID, &v));
    EXPECT_EPAC_ASSERT(PTAB_C, (void)epac_settings_get(&s, EPAC_PARAM_NODE_ID, NULL));
    EXPECT_EPAC_ASSERT(PTAB_C, (void)epac_settings_set(NULL, EPAC_PARAM_NODE_ID, 1.0f));
    EXPECT_EPAC_ASSERT(PTAB_C, (void)epac_drive_config_validate(NULL, 1.0e-3f, NULL));
    EXPECT_EPAC_ASSERT(PTAB_C, (void)epac_settings_validate(NULL, NULL));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_drive_defaults);
    RUN_TEST(test_drive_setting_ranges);
    RUN_TEST(test_node_id_63_is_the_broadcast_and_refused);
    RUN_TEST(test_telemetry_rate_against_the_period);
    RUN_TEST(test_tiny_telemetry_rates_refused_everywhere);
    RUN_TEST(test_settings_get_set_roundtrip);
    RUN_TEST(test_names_unique_and_findable);
    RUN_TEST(test_ids_match_the_dbc);
    RUN_TEST(test_in_range_flags);
    RUN_TEST(test_programmer_bugs_assert);
    RUN_TEST(test_every_range_at_both_ends);
    RUN_TEST(test_units_as_documented);
    return UNITY_END();
}
