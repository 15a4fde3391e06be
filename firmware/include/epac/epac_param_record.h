/*
 * epac_param_record.h - a drive's settings (epac_params.h) as a parameter
 * record (epac_pstore.h) and back: what ParamSave writes to the port's
 * store, what the drive loads at boot and on ParamLoad, and how the PIL
 * host hands its settings to the emulated MCU.
 *
 * A record lists (parameter id, value) pairs.  Loading one is all or
 * nothing: every entry must be a known parameter, each value must be in its
 * range (epac_settings_set) and the result must pass the same validation as
 * every other way in (epac_settings_validate); a record that fails any of
 * it changes nothing.
 */
#ifndef EPAC_PARAM_RECORD_H
#define EPAC_PARAM_RECORD_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "epac/epac_params.h"
#include "epac/epac_status.h"

/** Parameters of a drive: the compensator's and the drive's. */
#define EPAC_PARAM_RECORD_MAX_PARAMS \
    ((size_t)EPAC_PARAM_COUNT - 1u + (size_t)EPAC_PARAM_DRIVE_END - (size_t)EPAC_PARAM_DRIVE_FIRST)

/** Bytes of the largest record (every parameter): 16 + 8 n. */
#define EPAC_PARAM_RECORD_MAX_BYTES (16u + 8u * EPAC_PARAM_RECORD_MAX_PARAMS)

/**
 * Write s as a record with sequence number seq into buf (cap bytes): every
 * parameter in id order, or with writable_only only those writable over CAN
 * (a stored record leaves out dt, the port's timer, and node_id, its
 * wiring).  EPAC_OK with *len (bytes) and *count (entries); EPAC_ERR_RANGE
 * when cap is too small; EPAC_ERR_NOT_FINITE for a non-finite value (s was
 * not validated).
 */
epac_status_t epac_param_record_write(const epac_settings_t *s, bool writable_only, uint32_t seq,
                                      uint8_t *buf, size_t cap, size_t *len, size_t *count);

/**
 * Apply the record rec (len bytes) onto *s, then validate *s as a whole.
 * Returns EPAC_OK, or the first problem, with *bad naming the parameter
 * (EPAC_PARAM_NONE when the record itself is bad):
 *  - EPAC_ERR_EMPTY        no record (len < 4 or erased bytes);
 *  - EPAC_ERR_INPUT        not a valid record (magic, format, length, CRC);
 *  - EPAC_ERR_UNKNOWN_PARAM an id that is no parameter;
 *  - EPAC_ERR_READ_ONLY    a read-only parameter, unless allow_read_only;
 *  - EPAC_ERR_RANGE        a value outside its range, or a parameter twice;
 *  - any status of epac_settings_validate for the whole.
 * *s is written entry by entry, so on failure it is partly changed: apply
 * to a copy and keep it only on EPAC_OK.  *seq and *count (may be NULL)
 * are the record's sequence number and entries when it is valid.
 */
epac_status_t epac_param_record_apply(epac_settings_t *s, const uint8_t *rec, size_t len,
                                      bool allow_read_only, uint32_t *seq, size_t *count,
                                      epac_param_id_t *bad);

/** epac_param_record_apply without the final epac_settings_validate: for a
 *  caller that validates next itself (the drive, so that the validation
 *  does not nest inside this frame on the tick interrupt's stack).  *s is
 *  not valid until that validation passes. */
epac_status_t epac_param_record_apply_entries(epac_settings_t *s, const uint8_t *rec, size_t len,
                                              bool allow_read_only, uint32_t *seq,
                                              size_t *count, epac_param_id_t *bad);

#endif /* EPAC_PARAM_RECORD_H */
