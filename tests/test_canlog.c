/*
 * test_canlog.c - the candump -L line of a frame (sil/sil_canlog.c,
 * sil_canlog_format): the hand-written line against the snprintf format it
 * stands for, character for character, on random frames of every kind
 * (standard, extended, remote, error, every dlc, bytes past dlc), random
 * stamps from 0 to the largest uint64 microsecond count, interface names of
 * 1 to 31 characters, and every buffer size from 0 to one past the line
 * (too short: 0 and an empty string, as snprintf's truncation was reported);
 * the refusals.  The log's bytes in a run are also held by the SIL tests
 * (test_bus.c's test_log_content_exact and the Python CLI tests).
 */
#include "unity.h"

#include <inttypes.h>
#include <stdio.h>
#include <string.h>

#include "sil_canlog.h"
#include "sil_rng.h"

#define RANDOM_FRAMES 20000
#define RNG_SEED 20261223u
#define IFACE_LONGEST 31u
#define BIG_BUF 256u

void setUp(void)
{
}

void tearDown(void)
{
}

/* The line as snprintf writes it: the reference the hand-written one
 * must match (the format sil_canlog.h documents). */
static size_t reference_line(char *buf, size_t len, uint64_t t_us, const char *iface,
                             const epac_can_frame_t *f)
{
    static const char hex[] = "0123456789ABCDEF";
    char id[16];
    if ((f->flags & EPAC_CAN_FLAG_ERR) != 0u) {
        (void)snprintf(id, sizeof id, "%08" PRIX32, (uint32_t)((f->id & SIL_CAN_EFF_MAX) | SIL_CAN_ERR_FLAG));
    } else if ((f->flags & EPAC_CAN_FLAG_EXT) != 0u) {
        (void)snprintf(id, sizeof id, "%08" PRIX32, (uint32_t)(f->id & SIL_CAN_EFF_MAX));
    } else {
        (void)snprintf(id, sizeof id, "%03" PRIX32, (uint32_t)(f->id & SIL_CAN_SFF_MAX));
    }
    char data[20];
    size_t n = 0;
    if ((f->flags & EPAC_CAN_FLAG_RTR) != 0u && (f->flags & EPAC_CAN_FLAG_ERR) == 0u) {
        data[n++] = 'R';
        if (f->dlc > 0u) {
            data[n++] = hex[f->dlc];
        }
    } else {
        for (size_t i = 0; i < f->dlc; i++) {
            data[n++] = hex[f->data[i] >> 4];
            data[n++] = hex[f->data[i] & 0x0Fu];
        }
    }
    data[n] = '\0';
    const int w = snprintf(buf, len, "(%010" PRIu64 ".%06" PRIu64 ") %s %s#%s\n", t_us / 1000000u,
                           t_us % 1000000u, iface, id, data);
    return (w < 0 || (size_t)w >= len) ? 0u : (size_t)w;
}

/* A random frame: any kind (the flag bits the bus knows, in any mix), any
 * id of its width, any dlc 0..8 and random bytes also past dlc. */
static epac_can_frame_t random_frame(sil_rng_t *r)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof f);
    const uint64_t bits = sil_rng_next_u64(r);
    f.flags = (uint8_t)(bits & (EPAC_CAN_FLAG_EXT | EPAC_CAN_FLAG_RTR | EPAC_CAN_FLAG_ERR));
    const bool wide = (f.flags & (EPAC_CAN_FLAG_EXT | EPAC_CAN_FLAG_ERR)) != 0u;
    f.id = (uint32_t)(bits >> 32) & (wide ? SIL_CAN_EFF_MAX : SIL_CAN_SFF_MAX);
    f.dlc = (uint8_t)((bits >> 8) % 9u);
    const uint64_t d = sil_rng_next_u64(r);
    for (size_t i = 0; i < sizeof f.data; i++) {
        f.data[i] = (uint8_t)(d >> (8u * i));
    }
    return f;
}

/* A stamp of any size: small (a simulated run), around the Unix time of
 * today, or any uint64, in turn. */
static uint64_t random_stamp_us(sil_rng_t *r, int i)
{
    const uint64_t u = sil_rng_next_u64(r);
    switch (i % 3) {
    case 0:
        return u % 20000000u; /* 0 .. 20 s */
    case 1:
        return 1700000000000000u + u % 1000000000000000u;
    default:
        return u;
    }
}

static void random_iface(sil_rng_t *r, char *name)
{
    static const char chars[] = "abcdefghijklmnopqrstuvwxyz0123456789_.-";
    const size_t len = 1u + (size_t)(sil_rng_next_u64(r) % IFACE_LONGEST);
    for (size_t i = 0; i < len; i++) {
        name[i] = chars[sil_rng_next_u64(r) % (sizeof chars - 1u)];
    }
    name[len] = '\0';
}

/* The same characters and length as the snprintf reference. */
static void check_same(uint64_t t_us, const char *iface, const epac_can_frame_t *f)
{
    char want[BIG_BUF];
    char got[BIG_BUF];
    const size_t n_want = reference_line(want, sizeof want, t_us, iface, f);
    memset(got, 'x', sizeof got);
    const size_t n_got = sil_canlog_format(got, sizeof got, t_us, iface, f);
    TEST_ASSERT_TRUE(n_want > 0u);
    TEST_ASSERT_EQUAL_UINT32((uint32_t)n_want, (uint32_t)n_got);
    TEST_ASSERT_EQUAL_STRING(want, got);
    TEST_ASSERT_TRUE(n_got < SIL_CANLOG_LINE_MAX);
}

static void test_known_lines(void)
{
    const uint8_t d8[8] = {0xDE, 0xAD, 0xBE, 0xEF, 0x01, 0x23, 0x45, 0x67};
    epac_can_frame_t f;
    memset(&f, 0, sizeof f);
    char line[SIL_CANLOG_LINE_MAX];

    f.id = 0x021u;
    f.dlc = 2u;
    memcpy(f.data, d8, 8u);
    TEST_ASSERT_EQUAL_UINT32(37u, (uint32_t)sil_canlog_format(line, sizeof line, 0u, "inproc0", &f));
    TEST_ASSERT_EQUAL_STRING("(0000000000.000000) inproc0 021#DEAD\n", line);

    f.id = 0x1ABCDEF0u;
    f.flags = EPAC_CAN_FLAG_EXT;
    f.dlc = 8u;
    (void)sil_canlog_format(line, sizeof line, 1000u, "vcan0", &f);
    TEST_ASSERT_EQUAL_STRING("(0000000000.001000) vcan0 1ABCDEF0#DEADBEEF01234567\n", line);

    f.id = 0x123u;
    f.flags = EPAC_CAN_FLAG_RTR;
    f.dlc = 0u;
    (void)sil_canlog_format(line, sizeof line, 1500000u, "inproc0", &f);
    TEST_ASSERT_EQUAL_STRING("(0000000001.500000) inproc0 123#R\n", line);
    f.dlc = 4u;
    (void)sil_canlog_format(line, sizeof line, 1500000u, "inproc0", &f);
    TEST_ASSERT_EQUAL_STRING("(0000000001.500000) inproc0 123#R4\n", line);

    f.id = 0x004u;
    f.flags = EPAC_CAN_FLAG_ERR;
    f.dlc = 8u;
    memset(f.data, 0, sizeof f.data);
    f.data[1] = 0x04u;
    (void)sil_canlog_format(line, sizeof line, 1700000000123456u, "socketcand0", &f);
    TEST_ASSERT_EQUAL_STRING("(1700000000.123456) socketcand0 20000004#0004000000000000\n", line);

    /* more than 10 digits of seconds: wider, as %010 is */
    f.id = 0x7FFu;
    f.flags = 0u;
    f.dlc = 0u;
    (void)sil_canlog_format(line, sizeof line, UINT64_MAX, "can0", &f);
    TEST_ASSERT_EQUAL_STRING("(18446744073709.551615) can0 7FF#\n", line);
}

static void test_random_frames_match_snprintf(void)
{
    sil_rng_t r;
    sil_rng_seed(&r, RNG_SEED);
    char iface[IFACE_LONGEST + 1u];
    for (int i = 0; i < RANDOM_FRAMES; i++) {
        const epac_can_frame_t f = random_frame(&r);
        random_iface(&r, iface);
        check_same(random_stamp_us(&r, i), iface, &f);
    }
}

/* Every buffer size: the line when it fits with its NUL, else 0 and an
 * empty string, never a byte past len. */
static void test_every_buffer_size(void)
{
    sil_rng_t r;
    sil_rng_seed(&r, RNG_SEED + 1u);
    char iface[IFACE_LONGEST + 1u];
    for (int i = 0; i < 300; i++) {
        const epac_can_frame_t f = random_frame(&r);
        random_iface(&r, iface);
        const uint64_t t_us = random_stamp_us(&r, i);
        char want[BIG_BUF];
        const size_t n = reference_line(want, sizeof want, t_us, iface, &f);
        for (size_t len = 1u; len <= n + 2u; len++) {
            char got[BIG_BUF];
            memset(got, 'x', sizeof got);
            const size_t w = sil_canlog_format(got, len, t_us, iface, &f);
            if (len > n) {
                TEST_ASSERT_EQUAL_UINT32((uint32_t)n, (uint32_t)w);
                TEST_ASSERT_EQUAL_STRING(want, got);
            } else {
                TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)w);
                TEST_ASSERT_EQUAL_INT('\0', got[0]);
            }
            for (size_t k = len; k < sizeof got; k++) {
                TEST_ASSERT_EQUAL_INT('x', got[k]);
            }
        }
    }
}

static void test_refusals(void)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof f);
    char line[SIL_CANLOG_LINE_MAX];
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)sil_canlog_format(NULL, sizeof line, 0u, "can0", &f));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)sil_canlog_format(line, 0u, 0u, "can0", &f));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)sil_canlog_format(line, sizeof line, 0u, NULL, &f));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)sil_canlog_format(line, sizeof line, 0u, "can0", NULL));
    /* an interface name of 32 characters */
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)sil_canlog_format(line, sizeof line, 0u,
                                                             "abcdefghijklmnopqrstuvwxyz012345", &f));
    TEST_ASSERT_TRUE(sil_canlog_format(line, sizeof line, 0u, "abcdefghijklmnopqrstuvwxyz01234", &f) > 0u);
    f.dlc = 9u;
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)sil_canlog_format(line, sizeof line, 0u, "can0", &f));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_known_lines);
    RUN_TEST(test_random_frames_match_snprintf);
    RUN_TEST(test_every_buffer_size);
    RUN_TEST(test_refusals);
    return UNITY_END();
}
