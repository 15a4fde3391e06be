/*
 * test_status_fields.c - the status snapshot's one field list
 * (firmware/include/epac/epac_status_fields.h) against what is generated
 * from it: it covers epac_drive_status_t (a member the list forgets leaves
 * a hole wider than padding; the drive's copy of every field is checked in
 * tests/test_drive_frames.c), the PIL link carries each of them and refuses an enum byte beyond its
 * last value, and summary.json has each field it names, with its value.
 */
#include "unity.h"

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "epac/epac_drive.h"
#include "epac/epac_status_fields.h"
#include "pil/epac_pil_link.h"
#include "sil_run.h"
#include "sil_summary.h"

void setUp(void);
void tearDown(void);
void test_the_list_covers_the_struct(void);
void test_the_link_carries_every_field(void);
void test_the_link_refuses_an_enum_beyond_its_last_value(void);
void test_summary_json_has_every_field_it_names(void);

#include "status_fields_table.h"


void setUp(void)
{
}

void tearDown(void)
{
}

/* Every byte of the struct is a listed member's or padding shorter than a
 * word; no two members overlap.  A forgotten member of a word or more
 * always shows as a hole of 4 bytes or more; a forgotten byte shows unless
 * it sits beside padding (the layout alone cannot tell those apart). */
void test_the_list_covers_the_struct(void)
{
    uint8_t owner[sizeof(epac_drive_status_t)];
    memset(owner, 0, sizeof(owner));
    for (size_t i = 0; i < N_FIELDS; i++) {
        if (FIELDS[i].offset == SIZE_MAX) {
            continue;
        }
        TEST_ASSERT_TRUE(FIELDS[i].offset + FIELDS[i].size <= sizeof(owner));
        for (size_t b = 0; b < FIELDS[i].size; b++) {
            TEST_ASSERT_EQUAL_INT_MESSAGE(0, owner[FIELDS[i].offset + b], FIELDS[i].name);
            owner[FIELDS[i].offset + b] = 1u;
        }
    }
    size_t hole = 0;
    for (size_t b = 0; b < sizeof(owner); b++) {
        hole = owner[b] ? 0u : hole + 1u;
        TEST_ASSERT_TRUE_MESSAGE(hole < 4u, "a member of epac_drive_status_t is not in "
                                            "epac_status_fields.h");
    }
    size_t wire = 0;
    for (size_t i = 0; i < N_FIELDS; i++) {
        wire += FIELDS[i].wire_size;
    }
    TEST_ASSERT_EQUAL_UINT32(EPAC_PIL_STATUS_BYTES, (uint32_t)wire);
}


/* Distinct bytes in every field's place on the wire: get then put gives
 * the same bytes, and each field read back is its own (its offset). */
static void distinct_wire(uint8_t *p)
{
    size_t off = 0;
    for (size_t i = 0; i < N_FIELDS; i++) {
        const field_t *fd = &FIELDS[i];
        for (size_t b = 0; b < fd->wire_size; b++) {
            /* words: four distinct bytes, the top one below 0x7F (a float
             * of that pattern is finite) */
            uint8_t v = (uint8_t)(1u + i + 7u * b);
            if (fd->kind == 'p') {
                v = 0u;                                            /* padding: 0 */
            } else if (fd->kind == 'e') {
                v = (uint8_t)(i % (size_t)(fd->e8_max + 1));       /* a valid value */
            } else if (fd->kind == 'b') {
                v = 1u;
            }
            p[off + b] = v;
        }
        off += fd->wire_size;
    }
}

void test_the_link_carries_every_field(void)
{
    uint8_t in[EPAC_PIL_STATUS_BYTES];
    uint8_t out[EPAC_PIL_STATUS_BYTES];
    distinct_wire(in);
    epac_drive_status_t st;
    TEST_ASSERT_TRUE(epac_pil_get_status(in, sizeof(in), &st));
    memset(out, 0xEE, sizeof(out));
    TEST_ASSERT_EQUAL_UINT32(EPAC_PIL_STATUS_BYTES, (uint32_t)epac_pil_put_status(out, &st));
    TEST_ASSERT_EQUAL_MEMORY(in, out, sizeof(in));
    /* a word field holds its own bytes (the order is the list's) */
    size_t off = 0;
    for (size_t i = 0; i < N_FIELDS; i++) {
        if (FIELDS[i].wire_size == 4u) {
            uint32_t mem;
            memcpy(&mem, (const uint8_t *)&st + FIELDS[i].offset, 4u);
            const uint32_t wire = (uint32_t)in[off] | ((uint32_t)in[off + 1] << 8) |
                                  ((uint32_t)in[off + 2] << 16) | ((uint32_t)in[off + 3] << 24);
            TEST_ASSERT_EQUAL_UINT32_MESSAGE(wire, mem, FIELDS[i].name);
        }
        off += FIELDS[i].wire_size;
    }
}

void test_the_link_refuses_an_enum_beyond_its_last_value(void)
{
    uint8_t p[EPAC_PIL_STATUS_BYTES];
    epac_drive_status_t st;
    size_t off = 0;
    int enums = 0;
    for (size_t i = 0; i < N_FIELDS; i++) {
        if (FIELDS[i].e8_max >= 0) {
            distinct_wire(p);
            p[off] = (uint8_t)(FIELDS[i].e8_max + 1);
            TEST_ASSERT_FALSE_MESSAGE(epac_pil_get_status(p, sizeof(p), &st), FIELDS[i].name);
            p[off] = (uint8_t)FIELDS[i].e8_max;
            TEST_ASSERT_TRUE_MESSAGE(epac_pil_get_status(p, sizeof(p), &st), FIELDS[i].name);
            enums++;
        }
        off += FIELDS[i].wire_size;
    }
    TEST_ASSERT_EQUAL_INT(5, enums);   /* state, fault, clock, store result, stop target */
}

/* summary.json: every field the list names in "drive" or "counters" is
 * there, under its name, with the value it has in the snapshot. */
void test_summary_json_has_every_field_it_names(void)
{
    static sil_run_config_t rc;
    static sil_run_result_t res;
    sil_run_config_default(&rc);
    memset(&res, 0, sizeof(res));
    uint8_t wire[EPAC_PIL_STATUS_BYTES];
    distinct_wire(wire);
    TEST_ASSERT_TRUE(epac_pil_get_status(wire, sizeof(wire), &res.drive));
    const sil_summary_t sum = {.scenario = "sine", .rc = &rc, .seed = 1u, .res = &res,
                               .live = NULL};
    FILE *f = tmpfile();
    TEST_ASSERT_NOT_NULL(f);
    TEST_ASSERT_EQUAL_INT(0, sil_summary_write(f, &sum));
    static char text[65536];
    rewind(f);
    const size_t n = fread(text, 1u, sizeof(text) - 1u, f);
    fclose(f);
    text[n] = '\0';
    int named = 0;
    for (size_t i = 0; i < N_FIELDS; i++) {
        if (FIELDS[i].json_object == JSON_NONE) {
            continue;
        }
        uint32_t v;
        memcpy(&v, (const uint8_t *)&res.drive + FIELDS[i].offset, 4u);
        char want[96];
        snprintf(want, sizeof(want), "\"%s\": %lu", FIELDS[i].json_name, (unsigned long)v);
        TEST_ASSERT_TRUE_MESSAGE(strstr(text, want) != NULL, want);
        const char *object = (FIELDS[i].json_object == JSON_DRIVE) ? "\"drive\": {"
                                                                   : "\"counters\": {";
        const char *at = strstr(text, object);
        TEST_ASSERT_NOT_NULL(at);
        const char *end = strchr(at, '}');
        const char *hit = strstr(at, want);
        TEST_ASSERT_TRUE_MESSAGE(hit != NULL && hit < end, want);
        named++;
    }
    TEST_ASSERT_EQUAL_INT(26, named);   /* 18 in "drive", 8 in "counters" */
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_the_list_covers_the_struct);
    RUN_TEST(test_the_link_carries_every_field);
    RUN_TEST(test_the_link_refuses_an_enum_beyond_its_last_value);
    RUN_TEST(test_summary_json_has_every_field_it_names);
    return UNITY_END();
}
