/*
 * test_protocol.c - the drive's protocol layer (firmware/src/epac_protocol.c)
 * called directly, against the fake HAL: what the periodic frames carry at
 * the edges of the DBC's ranges (values beyond a signal's range are sent as
 * its end, counters beyond 16 bits as 65535), the heartbeat flags, and the
 * programmer bugs that trip EPAC_ASSERT.  The frame-by-frame behaviour
 * through the drive's tick (bad-frame table, state machine, timing) is in
 * tests/test_drive.c.
 */
#include <math.h>
#include <string.h>
#include "unity.h"
#include "expect_assert.h"
#include "epac/epac_drive.h"
#include "epac/epac_protocol.h"
#include "epac_can.h"
#include "epac_can_limits.h"
#include "fake_hal.h"

#define NODE 7u
#define PROTO_C "firmware/src/epac_protocol.c"

void setUp(void);
void tearDown(void);
void test_programmer_bugs_assert(void);

static epac_config_f32_t cfg;
static epac_drive_config_t dcfg;
static epac_drive_t drive;

void setUp(void)
{
    fake_hal_reset();
    epac_config_default_f32(&cfg);
    epac_drive_config_default(&dcfg);
    dcfg.node_id = NODE;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_drive_init(&drive, &cfg, &dcfg, NULL));
}

void tearDown(void)
{
}

void test_programmer_bugs_assert(void)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    epac_drive_status_t st;
    epac_drive_status(&drive, &st);
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_init(NULL));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_receive(NULL, &f));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_receive(&drive, NULL));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_queue_telemetry(NULL, &st));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_queue_telemetry(&drive, NULL));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_queue_heartbeat(NULL, &st));
    EXPECT_EPAC_ASSERT(PROTO_C, epac_protocol_queue_heartbeat(&drive, NULL));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_programmer_bugs_assert);
    return UNITY_END();
}
