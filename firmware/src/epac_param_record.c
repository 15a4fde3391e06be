/*
 * epac_param_record.c - settings <-> parameter record (see
 * epac_param_record.h).  Entry by entry, with no array of entries, so that
 * a load in the tick interrupt costs only a few words of stack.
 */
#include <stddef.h>
#include "epac/epac_config.h"
#include "epac/epac_param_record.h"
#include "epac/epac_pstore.h"

/* Bit of each parameter in a 64-bit "seen" mask: the compensator's ids as
 * they are, the drive's after them. */
_Static_assert((int)EPAC_PARAM_COUNT + ((int)EPAC_PARAM_DRIVE_END - (int)EPAC_PARAM_DRIVE_FIRST) <= 64,
               "every parameter needs a bit of the seen mask");
static uint64_t param_bit(epac_param_id_t id)
{
    const int i = ((int)id < (int)EPAC_PARAM_COUNT)
                      ? (int)id : (int)id - (int)EPAC_PARAM_DRIVE_FIRST + (int)EPAC_PARAM_COUNT;
    EPAC_ASSERT(i >= 0 && i < 64);   /* a shift by more is undefined */
    return (uint64_t)1u << (unsigned)i;
}

/* The parameter ids in record order; NONE past the last. */
static epac_param_id_t next_id(epac_param_id_t id)
{
    int i = (int)id + 1;
    if (i == (int)EPAC_PARAM_COUNT) {
        i = (int)EPAC_PARAM_DRIVE_FIRST;
    }
    return (i < (int)EPAC_PARAM_DRIVE_END) ? (epac_param_id_t)i : EPAC_PARAM_NONE;
}

epac_status_t epac_param_record_write(const epac_settings_t *s, bool writable_only, uint32_t seq,
                                      uint8_t *buf, size_t cap, size_t *len, size_t *count)
{
    EPAC_ASSERT(s != NULL && buf != NULL && len != NULL && count != NULL);
    *len = 0u;
    *count = 0u;
    size_t n = 0u;
    for (epac_param_id_t id = next_id(EPAC_PARAM_NONE); id != EPAC_PARAM_NONE; id = next_id(id)) {
        const epac_param_info_t *info = epac_param_info(id);
        if (writable_only && (info->flags & EPAC_PF_READ_ONLY) != 0u) {
            continue;
        }
        epac_pstore_entry_t e = {.id = (uint16_t)id, .value = 0.0f};
        (void)epac_settings_get(s, id, &e.value);   /* every id of the table reads */
        const epac_status_t st = epac_pstore_put_entry(buf, cap, n, &e);
        if (st != EPAC_OK) {
            return st;
        }
        n++;
    }
    const epac_status_t st = epac_pstore_seal(buf, cap, seq, n, len);
    if (st == EPAC_OK) {
        *count = n;
    }
    return st;
}

epac_status_t epac_param_record_apply(epac_settings_t *s, const uint8_t *rec, size_t len,
                                      bool allow_read_only, uint32_t *seq, size_t *count,
                                      epac_param_id_t *bad)
{
    const epac_status_t st =
        epac_param_record_apply_entries(s, rec, len, allow_read_only, seq, count, bad);
    return (st == EPAC_OK) ? epac_settings_validate(s, bad) : st;
}

epac_status_t epac_param_record_apply_entries(epac_settings_t *s, const uint8_t *rec, size_t len,
                                              bool allow_read_only, uint32_t *seq,
                                              size_t *count, epac_param_id_t *bad)
{
    EPAC_ASSERT(s != NULL && rec != NULL && bad != NULL);
    *bad = EPAC_PARAM_NONE;
    uint32_t rseq = 0u;
    size_t n = 0u;
    size_t used = 0u;
    epac_status_t st = epac_pstore_check(rec, len, &rseq, &n, &used);
    if (st != EPAC_OK) {
        return st;
    }
    if (seq != NULL) {
        *seq = rseq;
    }
    if (count != NULL) {
        *count = n;
    }
    uint64_t seen = 0u;
    for (size_t i = 0; i < n; i++) {
        epac_pstore_entry_t e;
        epac_pstore_get_entry(rec, i, &e);
        const epac_param_id_t id = (e.id < (uint16_t)EPAC_PARAM_ID_LIMIT) ? (epac_param_id_t)e.id
                                                                          : EPAC_PARAM_NONE;
        const epac_param_info_t *info = epac_param_info(id);
        if (info == NULL) {
            *bad = id;
            return EPAC_ERR_UNKNOWN_PARAM;
        }
        *bad = id;
        if (!allow_read_only && (info->flags & EPAC_PF_READ_ONLY) != 0u) {
            return EPAC_ERR_READ_ONLY;
        }
        const uint64_t bit = param_bit(id);
        if ((seen & bit) != 0u) {
            return EPAC_ERR_RANGE;   /* the same parameter twice */
        }
        seen |= bit;
        st = epac_settings_set(s, id, e.value);
        if (st != EPAC_OK) {
            return st;
        }
    }
    *bad = EPAC_PARAM_NONE;
    return EPAC_OK;
}
