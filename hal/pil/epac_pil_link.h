/*
 * epac_pil_link.h - the processor-in-the-loop link between the host (the
 * SIL's plant and bus) and the emulated MCU, over a serial line (QEMU's
 * USART1).  Lock step: the host sends one TICK, the MCU runs one drive tick
 * and answers one REPLY; nothing else moves.  Portable C, compiled into the
 * PIL image and into the host; tests/test_pil_link.c checks it.
 *
 * Frame: 0xA5, type (u8), length n (u16, little-endian; at most
 * EPAC_PIL_MAX_PAYLOAD), n payload bytes, CRC-16 (CCITT: poly 0x1021, init
 * 0xFFFF, no reflection; little-endian) over type, length and payload.
 * (Link protocol 3: the length grew from a u8 when the parameter record,
 * with the robust mode's ten parameters, outgrew 255 bytes.)  A receiver
 * that meets an unknown type, a length its type cannot have or one beyond
 * EPAC_PIL_MAX_PAYLOAD (checked on the header, before waiting for the
 * payload) or a bad CRC drops the frame, counts it and hunts for the next
 * 0xA5; the MCU answers NAK so the host can resend (the sequence number
 * tells a repeat from a new tick).
 *
 * Sequence: the MCU sends HELLO after reset; the host may send STORE (the
 * parameter store the MCU's port then holds), then SETUP (the settings the
 * drive starts from, the port's force limit); the MCU initialises the drive
 * exactly as a board does (defaults, then the store) and answers READY.
 * Then one TICK -> STATUS + REPLY per control period.  When the drive saves
 * its parameters inside a tick, the MCU sends STORE_WRITE and waits for
 * STORE_ACK before it goes on (the host keeps the store: a file).
 *
 * Payloads (all little-endian; f32 = IEEE 754 bits; CAN frame = id u32,
 * dlc u8, flags u8, data 8 bytes: 14 bytes; record = a parameter record of
 * epac/epac_pstore.h):
 *   HELLO  M->H  proto u8, reserved u8, clock source u8, reserved u8
 *   STORE  H->M  state u8 (0: the port has no store, 1: it has, 2: it has
 *                but cannot read it), the stored record's bytes as they
 *                are (none: an empty store)
 *   SETUP  H->M  force limit f32 [N] (+Inf: none), record of the settings
 *                (every parameter, dt and node_id included)
 *   READY  M->H  status u8 (epac_status_t of the settings or the drive's
 *                init), bad parameter id u8, boot store result u8
 *                (epac_store_result_t), reserved u8
 *   TICK   H->M  seq u32, time_us u32, enc_kind u8 (0 velocity, 1 count),
 *                enc_status u8 (0 ok, else the sensor fails this period),
 *                enc_value u32 (f32 m/s, or the encoder count), count_kind
 *                u8 (0: the host's port has no count, 1: count holds it),
 *                count u32 (the encoder's count, for the position; with
 *                enc_kind 1 the same as enc_value), n_rx u8, n_rx CAN frames
 *   STATUS M->H  seq u32, the drive's status snapshot after the tick
 *                (epac_pil_put_status: EPAC_PIL_STATUS_BYTES, the fields of
 *                epac_status_fields.h in its order)
 *   REPLY  M->H  seq u32, tick status u8, drive state u8, fault u8,
 *                amp_enable u8, u f32 [N] (the force commanded),
 *                v f32 [m/s] (as the drive read it), zhat f32 [m],
 *                vhat f32 [m/s], alpha_hat f32, exec_instr u32 (0 if not
 *                measured), n_tx u8, n_tx CAN frames
 *   STORE_WRITE M->H  record: the drive's ParamSave, to be stored
 *   STORE_ACK   H->M  status u8 (epac_status_t of the host's write)
 *   SETTINGS_QUERY H->M  (empty)
 *   SETTINGS    M->H  record of the settings in force (every parameter)
 *   QUIT   H->M  (empty) the MCU ends the emulation
 *   INJECT H->M  kind u8 (1 stack overflow, 2 bus fault, 3 assert): a fault
 *                for the fault-handler tests
 *   FAULT  M->H  kind u8 (0 fault, 1 assert), ipsr u32, u f32 (the force
 *                the port holds after the handler), amp_enable u8
 *   NAK    M->H  reason u8 (1 CRC, 2 type/length/state), last good seq u32
 */
#ifndef EPAC_PIL_LINK_H
#define EPAC_PIL_LINK_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "epac/epac_drive.h"
#include "epac/epac_status_fields.h"
#include "epac/epac_hal.h"

#define EPAC_PIL_SOF 0xA5u
#define EPAC_PIL_PROTO 4u
#define EPAC_PIL_HEADER 4u       /**< SOF, type, length (u16) */
/** The largest payload: a STORE of a stored record of EPAC_PSTORE_MAX_ENTRIES
 *  entries (16 + 8 * 64 bytes) and its state byte fits, with room. */
#define EPAC_PIL_MAX_PAYLOAD 640u
#define EPAC_PIL_MAX_FRAME (EPAC_PIL_HEADER + EPAC_PIL_MAX_PAYLOAD + 2u)
#define EPAC_PIL_MAX_CAN 8u      /**< CAN frames per TICK / REPLY */
#define EPAC_PIL_CAN_BYTES 14u
/** A status snapshot on the link: the length of the field list
 *  (firmware/include/epac/epac_status_fields.h), which both ends are built
 *  from */
#define EPAC_PIL_STATUS_BYTES (EPAC_STATUS_WIRE_BYTES)
#define EPAC_PIL_RECORD_MIN 16u  /**< the smallest parameter record (no entries) */

typedef enum {
    EPAC_PIL_HELLO = 0x80,
    EPAC_PIL_TICK = 0x01,
    EPAC_PIL_REPLY = 0x81,
    EPAC_PIL_QUIT = 0x02,
    EPAC_PIL_INJECT = 0x03,
    EPAC_PIL_FAULT = 0x83,
    EPAC_PIL_NAK = 0x8F,
    EPAC_PIL_STORE = 0x04,
    EPAC_PIL_SETUP = 0x05,
    EPAC_PIL_READY = 0x84,
    EPAC_PIL_STATUS = 0x85,
    EPAC_PIL_STORE_WRITE = 0x86,
    EPAC_PIL_STORE_ACK = 0x06,
    EPAC_PIL_SETTINGS_QUERY = 0x07,
    EPAC_PIL_SETTINGS = 0x87,
} epac_pil_type_t;

typedef struct {
    uint32_t seq;                 /**< tick number from the host */
    uint32_t time_us;             /**< the drive's clock this tick [us] */
    uint8_t enc_kind;             /**< 0 velocity, 1 count */
    uint8_t enc_status;           /**< 0 ok, else a sensor failure */
    uint32_t enc_value;           /**< f32 bits [m/s] or count */
    uint8_t count_kind;           /**< 0: no count, 1: count is the encoder's */
    uint32_t count;               /**< the encoder's count (the position) */
    uint8_t n_rx;                 /**< CAN frames for the drive */
    epac_can_frame_t rx[EPAC_PIL_MAX_CAN];
} epac_pil_tick_t;

typedef struct {
    uint32_t seq;                 /**< the TICK's seq */
    uint8_t status;               /**< epac_node_tick's status */
    uint8_t state;                /**< drive state */
    uint8_t fault;                /**< drive fault */
    uint8_t amp_enable;           /**< amplifier enable after the tick */
    float u_n;                    /**< force commanded [N] */
    float v_m_per_s;              /**< velocity the drive used [m/s] */
    float zhat_m;                 /**< observer ẑ [m] */
    float vhat_m_per_s;           /**< observer v̂ [m/s] */
    float alpha_hat;              /**< adapted α̂ [-] */
    uint32_t exec_instr;          /**< instructions of the tick, 0 = not measured */
    uint8_t n_tx;                 /**< CAN frames the drive sent */
    epac_can_frame_t tx[EPAC_PIL_MAX_CAN];
} epac_pil_reply_t;

/** CRC-16/CCITT-FALSE of len bytes continuing from crc (start 0xFFFF);
 *  crc16("123456789") = 0x29B1. */
uint16_t epac_pil_crc16(uint16_t crc, const uint8_t *p, size_t len);

/** Frame a payload: out gets 0xA5, type, len (u16), payload, CRC; returns the
 *  frame's size, 0 if len > EPAC_PIL_MAX_PAYLOAD. */
size_t epac_pil_frame(uint8_t *out, uint8_t type, const uint8_t *payload, size_t len);

/** Payload encoders (return the payload length) and decoders (false on a
 *  wrong length or a field out of range: n > EPAC_PIL_MAX_CAN, dlc > 8). */
size_t epac_pil_put_tick(uint8_t *p, const epac_pil_tick_t *t);
bool epac_pil_get_tick(const uint8_t *p, size_t len, epac_pil_tick_t *t);
size_t epac_pil_put_reply(uint8_t *p, const epac_pil_reply_t *r);
bool epac_pil_get_reply(const uint8_t *p, size_t len, epac_pil_reply_t *r);

/** The drive's status snapshot, every field in the order of
 *  firmware/include/epac/epac_status_fields.h (EPAC_PIL_STATUS_BYTES bytes,
 *  little-endian, floats bit for bit).  get: false on a wrong length or an
 *  enum byte (state, fault, clock, store result, stop target) that is no
 *  such value. */
size_t epac_pil_put_status(uint8_t *p, const epac_drive_status_t *st);
bool epac_pil_get_status(const uint8_t *p, size_t len, epac_drive_status_t *st);

/** Byte-wise frame receiver (resynchronising). */
typedef struct {
    uint8_t buf[EPAC_PIL_MAX_FRAME]; /**< frame being received */
    size_t have;                  /**< bytes in buf */
    uint32_t frames_ok;           /**< frames accepted */
    uint32_t crc_errors;          /**< frames dropped: bad header or CRC */
    uint32_t resync_bytes;        /**< bytes skipped hunting for 0xA5 */
} epac_pil_rx_t;

void epac_pil_rx_init(epac_pil_rx_t *rx);
/** Feed one byte; true when a whole frame with a good CRC has arrived:
 *  *type, *payload (inside rx->buf, valid until the next push) and *len. */
bool epac_pil_rx_push(epac_pil_rx_t *rx, uint8_t byte, uint8_t *type,
                      const uint8_t **payload, size_t *len);

#endif /* EPAC_PIL_LINK_H */
