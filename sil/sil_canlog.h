/*
 * sil_canlog.h - CAN frame validity, the length of a frame on the wire,
 * and the `candump -L` text form of a frame, shared by the bus, its log and
 * the tests.
 *
 * Line format (as can-utils' candump -L writes it, and as python-can's
 * can.LogReader and `cantools decode` read it):
 *     (SSSSSSSSSS.UUUUUU) IFACE ID#DATA
 * ID: 3 hex digits (standard), 8 (extended, or error frame with
 * CAN_ERR_FLAG 0x20000000 or-ed in); DATA: 2 upper-case hex digits per byte;
 * a remote frame is ID#R, or ID#R<dlc> when dlc > 0.
 */
#ifndef SIL_CANLOG_H
#define SIL_CANLOG_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "epac/epac_hal.h"

/** CAN_ERR_FLAG of linux/can.h: marks an error frame's id in the log. */
#define SIL_CAN_ERR_FLAG 0x20000000u
/** Largest standard (11-bit) id. */
#define SIL_CAN_SFF_MAX 0x7FFu
/** Largest extended (29-bit) id, also the error-class mask. */
#define SIL_CAN_EFF_MAX 0x1FFFFFFFu
/** Longest line sil_canlog_format writes, including '\n' and the NUL. */
#define SIL_CANLOG_LINE_MAX 96u

/** Is f a frame the bus accepts?  dlc <= 8, only known flag bits, standard
 *  id <= 0x7FF, extended or error id <= 0x1FFFFFFF. */
bool sil_can_frame_is_valid(const epac_can_frame_t *f);

/** Bits f occupies on a classic CAN 2.0 bus, interframe space included,
 *  with the WORST-CASE bit stuffing: nominal 47 + 8 n bits (11-bit id) or
 *  67 + 8 n (29-bit id), n data bytes (0 for a remote frame), plus
 *  floor((L - 1) / 4) stuff bits for the L = 34 + 8 n (or 54 + 8 n) bits
 *  from SOF to the end of the CRC that are stuffed.  So 8 data bytes take
 *  135 bits (11-bit) or 160 (29-bit).  Worst case, so that a bus model
 *  built on it never carries more than a real bus could, whatever the data
 *  (`epac-log report --stuffing worst` counts the same).  An error frame
 *  (a SocketCAN error report, not a frame of its own on the wire) takes 0;
 *  an invalid frame (sil_can_frame_is_valid) takes 0. */
uint32_t sil_can_frame_bits(const epac_can_frame_t *f);

/** Write the candump -L line of f, stamped t_us [us since the epoch or
 *  since simulation start], followed by '\n', into buf (NUL-terminated).
 *  Returns the length without the NUL, or 0 if it does not fit or the
 *  arguments are bad (NULL, iface longer than 31 characters). */
size_t sil_canlog_format(char *buf, size_t len, uint64_t t_us, const char *iface, const epac_can_frame_t *f);

#endif /* SIL_CANLOG_H */
