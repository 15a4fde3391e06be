/*
 * status_fields_table.h - the status field list (epac_status_fields.h) as
 * a table of offsets, sizes and kinds, for tests/test_status_fields.c and
 * tests/test_drive_frames.c and tests/test_node.c (the node's and the
 * drive's copies of it).
 */
#ifndef STATUS_FIELDS_TABLE_H
#define STATUS_FIELDS_TABLE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "epac/epac_drive.h"
#include "epac/epac_status_fields.h"

enum { JSON_NONE, JSON_DRIVE, JSON_COUNTERS };

typedef struct {
    char kind;              /* 'u' U8 or ID8, 'b' BOOL, 'e' E8, 'w' U32 or F32, 'p' PAD8 */
    const char *name;
    size_t offset;          /* in epac_drive_status_t (PAD8: SIZE_MAX) */
    size_t size;            /* sizeof the member (PAD8: 0) */
    size_t wire_size;       /* bytes on the PIL link */
    int e8_max;             /* E8: the last valid value, else -1 */
    int json_object;
    const char *json_name;
} field_t;

#define F_MEMBER(m) offsetof(epac_drive_status_t, m), sizeof(((epac_drive_status_t *)0)->m)
#define K_U8 'u'
#define K_ID8 'u'
#define K_BOOL 'b'
#define K_E8 'e'
#define K_U32 'w'
#define K_F32 'w'
#define K_PAD8 'p'
#define F_U8(m, max) F_MEMBER(m), 1u, -1
#define F_BOOL(m, max) F_MEMBER(m), 1u, -1
#define F_E8(m, max) F_MEMBER(m), 1u, (int)(max)
#define F_ID8(m, max) F_MEMBER(m), 1u, -1
#define F_U32(m, max) F_MEMBER(m), 4u, -1
#define F_F32(m, max) F_MEMBER(m), 4u, -1
#define F_PAD8(m, max) SIZE_MAX, 0u, 1u, -1
#define FIELD(kind, m, t, max, src, jo, jn) {K_##kind, #m, F_##kind(m, max), jo, jn},

static const field_t FIELDS[] = {EPAC_STATUS_FIELDS(FIELD)};
#define N_FIELDS (sizeof(FIELDS) / sizeof(FIELDS[0]))

/* For a copy written over a snapshot filled with `pattern`: the name of the
 * first listed field (padding aside) whose every byte still holds it, or
 * NULL; *checked counts the fields looked at. */
static inline const char *status_field_left_as(const epac_drive_status_t *st, uint8_t pattern,
                                               int *checked)
{
    const uint8_t *raw = (const uint8_t *)st;
    *checked = 0;
    for (size_t i = 0; i < N_FIELDS; i++) {
        if (FIELDS[i].kind == 'p') {
            continue;
        }
        bool all_pattern = true;
        for (size_t b = 0; b < FIELDS[i].size; b++) {
            all_pattern = all_pattern && raw[FIELDS[i].offset + b] == pattern;
        }
        if (all_pattern) {
            return FIELDS[i].name;
        }
        (*checked)++;
    }
    return NULL;
}

#endif /* STATUS_FIELDS_TABLE_H */
