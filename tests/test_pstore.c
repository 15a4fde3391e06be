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
#include "expect_assert.h"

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
void test_bad_contents_under_a_good_crc(void);
void test_decode_exact_cap_writes_no_more(void);
void test_locate_last_at_the_area_end(void);
void test_programmer_bugs_assert(void);
void test_limits_exactly(void);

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
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)off);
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

/* Re-seal the record's CRC after editing its bytes: the contents, not the
 * CRC, must then be what check refuses. */
static void reseal(uint8_t *buf, size_t n)
{
    const size_t body = 12u + 8u * n;
    const uint32_t crc = crc_bitwise(buf, body);
    for (unsigned k = 0; k < 4u; k++) {
        buf[body + k] = (uint8_t)(crc >> (8u * k));
    }
}

void test_bad_contents_under_a_good_crc(void)
{
    size_t len = 0u;
    /* reserved bits of the first entry and of the last */
    for (size_t i = 0; i < 3u; i += 2u) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(area, sizeof(area), 1u, three, 3u, &len));
        area[12u + 8u * i + 3u] = 0x01u;
        reseal(area, 3u);
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, decode_area(len));
    }
    /* a NaN and an infinity stored with a good CRC, first entry and last */
    static const uint8_t nan_le[4] = {0x00, 0x00, 0xC0, 0x7F};
    static const uint8_t inf_le[4] = {0x00, 0x00, 0x80, 0x7F};
    for (size_t i = 0; i < 3u; i += 2u) {
        for (int k = 0; k < 2; k++) {
            TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(area, sizeof(area), 1u, three, 3u, &len));
            memcpy(&area[12u + 8u * i + 4u], (k == 0) ? nan_le : inf_le, 4u);
            reseal(area, 3u);
            TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, decode_area(len));
        }
    }
    /* a count above the maximum, with a CRC over that many entries */
    static uint8_t big[12u + 8u * (EPAC_PSTORE_MAX_ENTRIES + 1u) + 4u];
    memset(big, 0, sizeof(big));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(big, sizeof(big), 1u, NULL, 0u, &len));
    memset(&big[12], 0, 4u);   /* the empty record's CRC: now entry 0, all zero */
    big[6] = (uint8_t)(EPAC_PSTORE_MAX_ENTRIES + 1u);
    reseal(big, EPAC_PSTORE_MAX_ENTRIES + 1u);
    uint32_t seq = 0u;
    size_t n = 0u;
    size_t used = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, epac_pstore_check(big, sizeof(big), &seq, &n, &used));
    /* ... and exactly the maximum is a record */
    big[6] = (uint8_t)EPAC_PSTORE_MAX_ENTRIES;
    reseal(big, EPAC_PSTORE_MAX_ENTRIES);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_check(big, sizeof(big), &seq, &n, &used));
    TEST_ASSERT_EQUAL_UINT32(EPAC_PSTORE_MAX_ENTRIES, (uint32_t)n);
    /* a record of 4 bytes or fewer is empty only when erased: 5 bytes of a
     * magic are damaged, not empty */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(area, sizeof(area), 1u, three, 3u, &len));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, decode_area(4u));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, decode_area(5u));
}

/* decode with room for exactly the record's entries works, and writes no
 * entry beyond them */
void test_decode_exact_cap_writes_no_more(void)
{
    size_t len = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(area, sizeof(area), 4u, three, 3u, &len));
    epac_pstore_entry_t out[4];
    memset(out, 0xA5, sizeof(out));
    uint32_t seq = 0u;
    size_t n = 0u;
    size_t used = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_decode(area, len, &seq, out, 3u, &n, &used));
    TEST_ASSERT_EQUAL_UINT32(3u, (uint32_t)n);
    epac_pstore_entry_t untouched;
    memset(&untouched, 0xA5, sizeof(untouched));
    TEST_ASSERT_EQUAL_MEMORY(&untouched, &out[3], sizeof(untouched));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(area, sizeof(area), 4u, three, 3u, &len));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_decode(area, len, &seq, out, 4u, &n, &used));
}

/* A sector whose end cuts the newest record: that record is damaged, as
 * long as what is left of it; a header cut with exactly 8 or 7 bytes left;
 * and a damaged count above 255 in a large sector. */
void test_locate_last_at_the_area_end(void)
{
    size_t off = 9u;
    size_t len = 9u;
    const epac_pstore_entry_t a = { 2u, 110.0f };
    const size_t o1 = append(0u, 1u, &a, 1u);
    const size_t o2 = append(o1, 2u, three, 3u);
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, epac_pstore_locate_last(area, o2 - 1u, &off, &len));
    TEST_ASSERT_EQUAL_UINT32((uint32_t)o1, (uint32_t)off);
    TEST_ASSERT_EQUAL_UINT32((uint32_t)(o2 - 1u - o1), (uint32_t)len);
    /* 8 bytes of the newest header left: its count is read, its size cut */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, epac_pstore_locate_last(area, o1 + 8u, &off, &len));
    TEST_ASSERT_EQUAL_UINT32(8u, (uint32_t)len);
    /* 7 bytes: the count is not all there */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, epac_pstore_locate_last(area, o1 + 7u, &off, &len));
    TEST_ASSERT_EQUAL_UINT32(7u, (uint32_t)len);
    /* a damaged count of 256 in a 4 KiB area: the header's claim, 2064 bytes */
    static uint8_t sector[4096];
    memset(sector, 0xFF, sizeof(sector));
    size_t rl = 0u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(sector, sizeof(sector), 1u, three, 3u, &rl));
    sector[6] = 0x00u;
    sector[7] = 0x01u;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, epac_pstore_locate_last(sector, sizeof(sector), &off, &len));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)off);
    TEST_ASSERT_EQUAL_UINT32((uint32_t)epac_pstore_record_size(256u), (uint32_t)len);
}

/* The limits at their edges: the maximum count and one more, room for one
 * entry less than asked, a header that is neither the magic nor the format
 * by one (either way) under a good CRC, a non-finite first entry, and what
 * a refusal leaves in the outputs. */
void test_limits_exactly(void)
{
    static uint8_t big[12u + 8u * (EPAC_PSTORE_MAX_ENTRIES + 1u) + 4u];
    static epac_pstore_entry_t many[EPAC_PSTORE_MAX_ENTRIES + 1u];
    for (size_t i = 0; i <= EPAC_PSTORE_MAX_ENTRIES; i++) {
        many[i] = (epac_pstore_entry_t){(uint16_t)(i + 1u), (float)i};
    }
    size_t len = 7u;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(big, sizeof(big), 1u, many,
                                                      EPAC_PSTORE_MAX_ENTRIES, &len));
    TEST_ASSERT_EQUAL_UINT32((uint32_t)epac_pstore_record_size(EPAC_PSTORE_MAX_ENTRIES), (uint32_t)len);
    len = 7u;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_pstore_encode(big, sizeof(big), 1u, many,
                                                             EPAC_PSTORE_MAX_ENTRIES + 1u, &len));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)len);
    len = 7u;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_pstore_seal(big, sizeof(big), 1u,
                                                           EPAC_PSTORE_MAX_ENTRIES + 1u, &len));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)len);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_seal(big, sizeof(big), 1u, EPAC_PSTORE_MAX_ENTRIES, &len));
    /* a buffer of exactly the record's size is enough, one byte less is not */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(area, epac_pstore_record_size(3u), 1u, three, 3u, &len));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_pstore_encode(area, epac_pstore_record_size(3u) - 1u, 1u,
                                                             three, 3u, &len));
    /* put_entry: entry i needs the room of i + 1 entries */
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_pstore_put_entry(big, epac_pstore_record_size(2u) - 1u,
                                                                1u, &three[0]));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_put_entry(big, epac_pstore_record_size(2u), 1u, &three[0]));
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, epac_pstore_put_entry(area, sizeof(area), EPAC_PSTORE_MAX_ENTRIES + 1u,
                                                                &three[0]));
    /* a NaN in the first entry */
    const epac_pstore_entry_t nan_first[2] = {{1u, NAN}, {2u, 1.0f}};
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_NOT_FINITE, epac_pstore_encode(area, sizeof(area), 1u, nan_first, 2u, &len));
    /* the header's magic and format, off by one either way, resealed */
    static const uint32_t magics[2] = {EPAC_PSTORE_MAGIC + 1u, EPAC_PSTORE_MAGIC - 1u};
    static const uint8_t formats[2] = {0u, 2u};
    for (int k = 0; k < 2; k++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(area, sizeof(area), 1u, three, 3u, &len));
        for (unsigned b = 0; b < 4u; b++) {
            area[b] = (uint8_t)(magics[k] >> (8u * b));
        }
        reseal(area, 3u);
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, decode_area(len));
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(area, sizeof(area), 1u, three, 3u, &len));
        area[4] = formats[k];
        reseal(area, 3u);
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, decode_area(len));
        /* a refused check leaves no count and no size */
        uint32_t seq = 0u;
        size_t n = 5u;
        size_t used = 5u;
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, epac_pstore_check(area, len, &seq, &n, &used));
        TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)n);
        TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)used);
    }
    /* an area of 5 bytes of garbage: damaged, all 5 */
    memset(area, 0xFF, sizeof(area));
    area[0] = 0x00u;
    size_t off = 9u;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_INPUT, epac_pstore_locate_last(area, 5u, &off, &len));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)off);
    TEST_ASSERT_EQUAL_UINT32(5u, (uint32_t)len);
}

#define PSTORE_C "firmware/src/epac_pstore.c"
void test_programmer_bugs_assert(void)
{
    uint32_t seq = 0u;
    size_t n = 0u;
    size_t used = 0u;
    size_t len = 0u;
    epac_pstore_entry_t e = three[0];
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_crc32(0u, NULL, 1u));
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_pstore_put_entry(NULL, 64u, 0u, &e));
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_pstore_put_entry(area, 64u, 0u, NULL));
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_pstore_seal(NULL, 64u, 1u, 0u, &len));
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_pstore_seal(area, 64u, 1u, 0u, NULL));
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_pstore_encode(NULL, 64u, 1u, three, 1u, &len));
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_pstore_encode(area, 64u, 1u, three, 1u, NULL));
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_pstore_encode(area, 64u, 1u, NULL, 1u, &len));
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_pstore_check(NULL, 64u, &seq, &n, &used));
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_pstore_check(area, 64u, NULL, &n, &used));
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_pstore_check(area, 64u, &seq, NULL, &used));
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_pstore_check(area, 64u, &seq, &n, NULL));
    EXPECT_EPAC_ASSERT(PSTORE_C, epac_pstore_get_entry(NULL, 0u, &e));
    EXPECT_EPAC_ASSERT(PSTORE_C, epac_pstore_get_entry(area, 0u, NULL));
    EXPECT_EPAC_ASSERT(PSTORE_C, epac_pstore_get_entry(area, EPAC_PSTORE_MAX_ENTRIES, &e));
    EXPECT_EPAC_ASSERT(PSTORE_C, epac_pstore_get_entry(area, EPAC_PSTORE_MAX_ENTRIES + 1u, &e));
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_pstore_decode(NULL, 64u, &seq, &e, 1u, &n, &used));
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_pstore_decode(area, 64u, NULL, &e, 1u, &n, &used));
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_pstore_decode(area, 64u, &seq, &e, 1u, NULL, &used));
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_pstore_decode(area, 64u, &seq, &e, 1u, &n, NULL));
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_pstore_decode(area, 64u, &seq, NULL, 1u, &n, &used));
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_pstore_locate_last(NULL, 64u, &n, &used));
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_pstore_locate_last(area, 64u, NULL, &used));
    EXPECT_EPAC_ASSERT(PSTORE_C, (void)epac_pstore_locate_last(area, 64u, &n, NULL));
    /* and valid calls at the edges do not assert */
    TEST_ASSERT_EQUAL_HEX32(0u, epac_crc32(0u, NULL, 0u));
    epac_pstore_get_entry(area, EPAC_PSTORE_MAX_ENTRIES - 1u, &e);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_encode(area, sizeof(area), 1u, NULL, 0u, &len));
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_pstore_decode(area, len, &seq, NULL, 0u, &n, &used));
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
    RUN_TEST(test_bad_contents_under_a_good_crc);
    RUN_TEST(test_decode_exact_cap_writes_no_more);
    RUN_TEST(test_locate_last_at_the_area_end);
    RUN_TEST(test_programmer_bugs_assert);
    RUN_TEST(test_limits_exactly);
    return UNITY_END();
}
