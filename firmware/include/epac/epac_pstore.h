/*
 * epac_pstore.h - the persistent parameter record: a list of (parameter id,
 * value) pairs with a sequence number and a CRC-32, laid out byte by byte
 * (little-endian) so that the MCU and the host read the same bytes.  A port
 * keeps records in a flash sector (hal/stm32f405/f405_flash.c) or a file;
 * records are appended, the valid one with the highest sequence number wins,
 * and a bad CRC (torn write, worn cell) makes a record count as absent: the
 * caller then starts from its defaults.
 *
 * Record layout (all fields little-endian):
 *   0  u32 magic EPAC_PSTORE_MAGIC        4  u16 format (1)   6  u16 count n
 *   8  u32 sequence number
 *  12  n x { u16 parameter id, u16 reserved (0), f32 value (IEEE 754 bits) }
 *  12 + 8n  u32 CRC-32 (IEEE 802.3, reflected, init and final xor 0xFFFFFFFF)
 *           over bytes 0 .. 12 + 8n - 1
 * Total 16 + 8n bytes, a multiple of 4 (flash programs 32-bit words).
 * Erased flash reads 0xFF: a magic of 0xFFFFFFFF is the end of the records.
 */
#ifndef EPAC_PSTORE_H
#define EPAC_PSTORE_H

#include <stddef.h>
#include <stdint.h>
#include "epac/epac_status.h"

#define EPAC_PSTORE_MAGIC 0x53504145u   /* "EAPS" read little-endian */
#define EPAC_PSTORE_FORMAT 1u
#define EPAC_PSTORE_MAX_ENTRIES 64u

/** One stored parameter. */
typedef struct {
    uint16_t id;            /**< parameter id (epac_params.h / the DBC) */
    float value;            /**< its value, in the parameter's unit */
} epac_pstore_entry_t;

/** CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320) of len bytes,
 *  continuing from crc (start with 0); crc32("123456789") = 0xCBF43926. */
uint32_t epac_crc32(uint32_t crc, const uint8_t *data, size_t len);

/** Bytes a record of n entries takes: 16 + 8 n. */
size_t epac_pstore_record_size(size_t n);

/** Record-at-a-time access, for callers that keep no array of entries (the
 *  drive, on the tick's stack budget): put_entry writes entry i of the
 *  record being built in buf (cap bytes; EPAC_ERR_RANGE when it does not
 *  fit or i >= EPAC_PSTORE_MAX_ENTRIES); seal writes the header for n
 *  entries and the CRC (EPAC_ERR_RANGE, or EPAC_ERR_NOT_FINITE when an
 *  entry's value is NaN or Inf: never stored), *len the record's size. */
epac_status_t epac_pstore_put_entry(uint8_t *buf, size_t cap, size_t i,
                                    const epac_pstore_entry_t *e);
epac_status_t epac_pstore_seal(uint8_t *buf, size_t cap, uint32_t seq, size_t n,
                               size_t *len);

/** Check the record at the start of buf (len bytes available) as
 *  epac_pstore_decode does, without copying entries out: EPAC_OK with
 *  *seq, *n and *used; EPAC_ERR_EMPTY; EPAC_ERR_INPUT (then *used is 0). */
epac_status_t epac_pstore_check(const uint8_t *buf, size_t len, uint32_t *seq, size_t *n,
                                size_t *used);

/** Entry i (< n) of a record that epac_pstore_check accepted. */
void epac_pstore_get_entry(const uint8_t *rec, size_t i, epac_pstore_entry_t *e);

/** Write a record of n entries with sequence number seq into buf.
 *  EPAC_ERR_RANGE when n > EPAC_PSTORE_MAX_ENTRIES or cap is too small;
 *  EPAC_ERR_NOT_FINITE when a value is NaN or Inf (never stored). */
epac_status_t epac_pstore_encode(uint8_t *buf, size_t cap, uint32_t seq,
                                 const epac_pstore_entry_t *entries, size_t n,
                                 size_t *len);

/** Read the record at the start of buf (len bytes available).
 *  EPAC_OK: *seq, entries[0..*n) and *used (its size) are set.
 *  EPAC_ERR_EMPTY: erased flash (magic 0xFFFFFFFF) or len < 4: no record.
 *  EPAC_ERR_INPUT: not a valid record (magic, format, count, length, CRC,
 *  reserved bits, non-finite value); *used is 0.
 *  EPAC_ERR_RANGE: valid, but more entries than cap. */
epac_status_t epac_pstore_decode(const uint8_t *buf, size_t len, uint32_t *seq,
                                 epac_pstore_entry_t *entries, size_t cap,
                                 size_t *n, size_t *used);

/** The last record of an area of appended records, valid or not: its
 *  offset and length (up to the area's end when its header is unreadable).
 *  EPAC_OK: a valid record; EPAC_ERR_INPUT: the chain ends in a damaged
 *  record (which a reader must see as such); EPAC_ERR_EMPTY: none. */
epac_status_t epac_pstore_locate_last(const uint8_t *area, size_t area_len, size_t *off,
                                      size_t *len);

#endif /* EPAC_PSTORE_H */
