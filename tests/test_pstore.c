/*
 * test_pstore.c - the persistent parameter record (firmware/src/epac_pstore.c):
 * the CRC against its check value and a bitwise reference, encode/decode
 * round trips, the exact byte layout, every rejection (erased, magic, format,
 * count, truncation, CRC, reserved bits, non-finite), every single-bit flip
 * detected, the record-at-a-time access, and the append rule of a sector
 * (the last record is the one a port reads, valid or damaged).
 */
#include "unity.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "epac/epac_pstore.h"

#define TOL_EXACT 0.0f     /* stored floats come back bit for bit */

void setUp(void);
void tearDown(void);
void test_crc_check_value(void);
void test_crc_matches_bitwise_reference(void);
void test_roundtrip(void);
void test_layout_bytes(void);
void test_empty_and_bad_headers(void);
void test_truncated_and_crc(void);
void test_every_bit_flip_detected(void);
void test_encode_refuses(void);
void test_decode_cap(void);
void test_locate_last(void);
void test_locate_last_damaged(void);
void test_entry_at_a_time(void);

static uint8_t area[1024];
static const epac_pstore_entry_t three[3] = {
    { 2u, 100.0f }, { 11u, 50.0f }, { 32u, 250.0f },
};

void setUp(void)
{
    memset(area, 0xFF, sizeof(area));   /* erased flash */
}

void tearDown(void)
{
}

static uint32_t crc_bitwise(const uint8_t *p, size_t n)
{
    uint32_t c = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int b = 0; b < 8; b++) {
            c = (c & 1u) ? (c >> 1) ^ 0xEDB88320u : (c >> 1);
        }
    }
    return ~c;
}

void test_crc_check_value(void)
{
    const uint8_t s[] = "123456789";
    TEST_ASSERT_EQUAL_HEX32(0xCBF43926u, epac_crc32(0u, s, 9u));
    TEST_ASSERT_EQUAL_HEX32(0x00000000u, epac_crc32(0u, s, 0u));
    /* continuing a CRC over two pieces equals one pass */
    TEST_ASSERT_EQUAL_HEX32(0xCBF43926u, epac_crc32(epac_crc32(0u, s, 4u), &s[4], 5u));
}

void test_crc_matches_bitwise_reference(void)
{
    uint8_t buf[300];
    uint32_t x = 12345u;
    for (size_t i = 0; i < sizeof(buf); i++) {
        x = x * 1103515245u + 12345u;
        buf[i] = (uint8_t)(x >> 16);
    }
    for (size_t n = 0; n <= sizeof(buf); n += 7u) {
        TEST_ASSERT_EQUAL_HEX32(crc_bitwise(buf, n), epac_crc32(0u, buf, n));
    }
}

void test_roundtrip(void)
{
    size_t len = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(area, sizeof(area), 7u, three, 3u, &len));
    TEST_ASSERT_EQUAL_UINT32(16u + 8u * 3u, (uint32_t)len);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)(len % 4u));
    epac_pstore_entry_t out[4];
    uint32_t seq = 0u;
    size_t n = 0u;
    size_t used = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_decode(area, len, &seq, out, 4u, &n, &used));
    TEST_ASSERT_EQUAL_UINT32(7u, seq);
    TEST_ASSERT_EQUAL_UINT32(3u, (uint32_t)n);
    TEST_ASSERT_EQUAL_UINT32((uint32_t)len, (uint32_t)used);
    for (size_t i = 0; i < 3u; i++) {
        TEST_ASSERT_EQUAL_UINT16(three[i].id, out[i].id);
        TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, three[i].value, out[i].value);
    }
    /* zero entries is a valid record (all defaults) */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(area, sizeof(area), 1u, NULL, 0u, &len));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_decode(area, len, &seq, out, 4u, &n, &used));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)n);
}

void test_layout_bytes(void)
{
    const epac_pstore_entry_t one = { 0x0102u, 1.0f };   /* 1.0f = 0x3F800000 */
    size_t len = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(area, sizeof(area), 0x0A0B0C0Du, &one, 1u, &len));
    const uint8_t want[20] = {
        0x45, 0x41, 0x50, 0x53, 0x01, 0x00, 0x01, 0x00, 0x0D, 0x0C, 0x0B, 0x0A,
        0x02, 0x01, 0x00, 0x00, 0x00, 0x00, 0x80, 0x3F,
    };
    TEST_ASSERT_EQUAL_HEX8_ARRAY(want, area, 20u);
    const uint32_t crc = crc_bitwise(area, 20u);
    const uint8_t crc_le[4] = { (uint8_t)crc, (uint8_t)(crc >> 8), (uint8_t)(crc >> 16),
                                (uint8_t)(crc >> 24) };
    TEST_ASSERT_EQUAL_HEX8_ARRAY(crc_le, &area[20], 4u);
}

static epac_status_t decode_area(size_t len)
{
    epac_pstore_entry_t out[8];
    uint32_t seq = 0u;
    size_t n = 0u;
    size_t used = 0u;
    return epac_pstore_decode(area, len, &seq, out, 8u, &n, &used);
}

void test_empty_and_bad_headers(void)
{
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_EMPTY, decode_area(sizeof(area)));   /* erased */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_EMPTY, decode_area(3u));
    size_t len = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(area, sizeof(area), 1u, three, 3u, &len));
    area[0] ^= 0x01u;                                         /* magic */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, decode_area(len));
    area[0] ^= 0x01u;
    area[4] = 2u;                                             /* format */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, decode_area(len));
    area[4] = 1u;
    area[6] = 0xFFu;                                          /* count beyond the area */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, decode_area(len));
    area[6] = 3u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, decode_area(len));
}

void test_truncated_and_crc(void)
{
    size_t len = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(area, sizeof(area), 1u, three, 3u, &len));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, decode_area(len - 1u));
    area[len - 1u] ^= 0x80u;                                  /* CRC byte */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, decode_area(len));
    area[len - 1u] ^= 0x80u;
    /* a torn write: the tail still erased */
    memset(&area[len - 6u], 0xFF, 6u);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, decode_area(len));
}

void test_every_bit_flip_detected(void)
{
    size_t len = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(area, sizeof(area), 9u, three, 3u, &len));
    uint32_t detected = 0u;
    for (size_t byte = 0; byte < len; byte++) {
        for (unsigned bit = 0; bit < 8u; bit++) {
            area[byte] ^= (uint8_t)(1u << bit);
            const epac_status_t st = decode_area(len);
            /* flipping the magic's top bits can only give "empty" if all
             * four bytes became 0xFF, which one flip cannot do */
            if (st == EPAC_ERR_INPUT) {
                detected++;
            }
            area[byte] ^= (uint8_t)(1u << bit);
        }
    }
    TEST_ASSERT_EQUAL_UINT32((uint32_t)(len * 8u), detected);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, decode_area(len));
}

void test_encode_refuses(void)
{
    size_t len = 99u;
    epac_pstore_entry_t bad[2] = { { 1u, 1.0f }, { 2u, NAN } };
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_FINITE, epac_pstore_encode(area, sizeof(area), 1u, bad, 2u, &len));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)len);
    bad[1].value = INFINITY;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_FINITE, epac_pstore_encode(area, sizeof(area), 1u, bad, 2u, &len));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_pstore_encode(area, 16u + 8u * 3u - 1u, 1u, three, 3u, &len));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_pstore_encode(area, sizeof(area), 1u, three,
                                                             EPAC_PSTORE_MAX_ENTRIES + 1u, &len));
    /* nothing was written by the refusals */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_EMPTY, decode_area(sizeof(area)));
}

void test_decode_cap(void)
{
    size_t len = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(area, sizeof(area), 4u, three, 3u, &len));
    epac_pstore_entry_t out[2];
    uint32_t seq = 0u;
    size_t n = 9u;
    size_t used = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_pstore_decode(area, len, &seq, out, 2u, &n, &used));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)n);
    TEST_ASSERT_EQUAL_UINT32((uint32_t)len, (uint32_t)used);
}

static size_t append(size_t off, uint32_t seq, const epac_pstore_entry_t *e, size_t n)
{
    size_t len = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(&area[off], sizeof(area) - off, seq, e, n, &len));
    return off + len;
}

void test_locate_last(void)
{
    size_t off = 1u;
    size_t len = 1u;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_EMPTY, epac_pstore_locate_last(area, sizeof(area), &off, &len));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)len);
    const epac_pstore_entry_t a = { 2u, 110.0f };
    const epac_pstore_entry_t b = { 2u, 120.0f };
    const size_t o1 = append(0u, 5u, &a, 1u);
    const size_t o2 = append(o1, 6u, &b, 1u);
    const size_t o3 = append(o2, 3u, three, 3u);   /* the last one, whatever its number */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_locate_last(area, sizeof(area), &off, &len));
    TEST_ASSERT_EQUAL_UINT32((uint32_t)o2, (uint32_t)off);
    TEST_ASSERT_EQUAL_UINT32((uint32_t)(o3 - o2), (uint32_t)len);
    /* an area that ends exactly after the records */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_locate_last(area, o3, &off, &len));
    TEST_ASSERT_EQUAL_UINT32((uint32_t)o2, (uint32_t)off);
}

void test_locate_last_damaged(void)
{
    size_t off = 0u;
    size_t len = 0u;
    const epac_pstore_entry_t a = { 2u, 110.0f };
    const size_t o1 = append(0u, 1u, &a, 1u);
    const size_t o2 = append(o1, 2u, three, 3u);
    area[o2 - 2u] ^= 0x10u;                /* the newest record is torn: its CRC */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, epac_pstore_locate_last(area, sizeof(area), &off, &len));
    TEST_ASSERT_EQUAL_UINT32((uint32_t)o1, (uint32_t)off);   /* not the older good one */
    TEST_ASSERT_EQUAL_UINT32((uint32_t)(o2 - o1), (uint32_t)len);
    /* a damaged count: to the end of the area */
    area[o1 + 6u] = 0xFFu;
    area[o1 + 7u] = 0x7Fu;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, epac_pstore_locate_last(area, sizeof(area), &off, &len));
    TEST_ASSERT_EQUAL_UINT32((uint32_t)(sizeof(area) - o1), (uint32_t)len);
    /* a header cut short by the end of the area */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, epac_pstore_locate_last(area, o1 + 6u, &off, &len));
    TEST_ASSERT_EQUAL_UINT32(6u, (uint32_t)len);
    /* garbage at the start */
    area[0] = 0x00u;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, epac_pstore_locate_last(area, sizeof(area), &off, &len));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)off);
}

void test_entry_at_a_time(void)
{
    /* put_entry + seal gives the bytes encode gives */
    uint8_t buf[64];
    memset(buf, 0xEE, sizeof(buf));
    for (size_t i = 0; i < 3u; i++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_put_entry(buf, sizeof(buf), i, &three[i]));
    }
    size_t len = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_seal(buf, sizeof(buf), 9u, 3u, &len));
    size_t len2 = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(area, sizeof(area), 9u, three, 3u, &len2));
    TEST_ASSERT_EQUAL_UINT32((uint32_t)len2, (uint32_t)len);
    TEST_ASSERT_EQUAL_HEX8_ARRAY(area, buf, len);
    /* check + get_entry read it back */
    uint32_t seq = 0u;
    size_t n = 0u;
    size_t used = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_check(buf, len, &seq, &n, &used));
    TEST_ASSERT_EQUAL_UINT32(9u, seq);
    TEST_ASSERT_EQUAL_UINT32(3u, (uint32_t)n);
    TEST_ASSERT_EQUAL_UINT32((uint32_t)len, (uint32_t)used);
    epac_pstore_entry_t e;
    epac_pstore_get_entry(buf, 2u, &e);
    TEST_ASSERT_EQUAL_UINT16(32u, e.id);
    TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, 250.0f, e.value);
    /* refusals: no room, too many, a non-finite value */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_pstore_put_entry(buf, 23u, 1u, &three[0]));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_pstore_put_entry(area, sizeof(area),
                                                                EPAC_PSTORE_MAX_ENTRIES, &three[0]));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_pstore_seal(buf, 39u, 1u, 3u, &len));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)len);
    const epac_pstore_entry_t bad = { 2u, NAN };
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_put_entry(buf, sizeof(buf), 1u, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_FINITE, epac_pstore_seal(buf, sizeof(buf), 1u, 3u, &len));
    /* check: the rejections decode has */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_EMPTY, epac_pstore_check(buf, 3u, &seq, &n, &used));
    buf[0] ^= 1u;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, epac_pstore_check(buf, sizeof(buf), &seq, &n, &used));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)used);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_crc_check_value);
    RUN_TEST(test_crc_matches_bitwise_reference);
    RUN_TEST(test_roundtrip);
    RUN_TEST(test_layout_bytes);
    RUN_TEST(test_empty_and_bad_headers);
    RUN_TEST(test_truncated_and_crc);
    RUN_TEST(test_every_bit_flip_detected);
    RUN_TEST(test_encode_refuses);
    RUN_TEST(test_decode_cap);
    RUN_TEST(test_locate_last);
    RUN_TEST(test_locate_last_damaged);
    RUN_TEST(test_entry_at_a_time);
    return UNITY_END();
}
