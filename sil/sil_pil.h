/*
 * sil_pil.h - the PIL firmware target: the drive runs on an emulated
 * Cortex-M4F (qemu-system-arm -M netduinoplus2, the STM32F405 image
 * build/stm32f405/epac-pil.elf), in lock step with the SIL over the PIL
 * link (hal/pil/epac_pil_link.h, QEMU's USART1 on a unix socket).
 *
 * Per control period the host does what the local target's HAL calls do
 * in the same order: it samples the encoder through the SIL port (the same
 * sensor model, once), takes the frames queued for the drive's bus
 * endpoint (up to EPAC_PIL_MAX_CAN; the rest wait for the next period, as
 * in a controller's FIFO), sends TICK; the MCU runs epac_node_tick and
 * answers STATUS (its status snapshot) and REPLY (the force, the power
 * stage, the frames it sent); the host hands the force and the stage's
 * state to the SIL port and the frames to the bus endpoint.  The world, the
 * bus, the trace and the metrics then cannot tell the two targets apart.
 *
 * Start: the drive's settings go over whole (SETUP: every parameter, and
 * the SIL actuator's force limit, which the local target's HAL reports);
 * with a parameter store the file's record goes first (STORE) and the MCU's
 * drive loads it as a board does; a ParamSave comes back (STORE_WRITE) and
 * is written to the file (sil_port_store_put).
 *
 * Time: every wait for the MCU is bounded by timeout_s of wall time (QEMU
 * under load is slow, never wrong: the default is generous); nothing is
 * judged by wall-clock speed.
 */
#ifndef SIL_PIL_H
#define SIL_PIL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>
#include "epac/epac_drive.h"
#include "pil/epac_pil_link.h"
#include "sil_bus.h"
#include "sil_port.h"

typedef struct {
    const char *elf;       /* the PIL image; NULL = build/stm32f405/epac-pil.elf beside
                              the running binary's build/bin */
    const char *qemu;      /* the emulator; NULL = $QEMU_ARM or qemu-system-arm */
    double timeout_s;      /* longest wait for one answer of the MCU, wall s */
    bool icount;           /* run QEMU with -icount shift=0: the MCU's clock
                              advances 1 ns per instruction, so its time within a
                              tick is the tick's own and repeatable, and
                              exec_instr counts the instructions of each tick */
} sil_pil_config_t;

/** Defaults: the image beside the binary, qemu-system-arm, 120 s, icount. */
void sil_pil_config_default(sil_pil_config_t *pc);

typedef struct {
    pid_t qemu;            /* the emulator's process, or 0 */
    int fd;                /* the USART1 socket, or -1 */
    char dir[256];         /* temporary folder: the socket, QEMU's output */
    double timeout_s;      /* see sil_pil_config_t */
    bool icount;           /* ... */
    epac_pil_rx_t rx;      /* frame receiver */
    uint32_t seq;          /* last TICK's sequence number */
    uint8_t hello[4];      /* the MCU's HELLO: link protocol, encoder init, clock source */
    uint8_t ready[4];      /* its READY: status, bad parameter, boot store result */
    uint64_t ticks;        /* periods run on the MCU, count */
    uint64_t resends;      /* TICKs sent again after a NAK, count */
    uint64_t bridge_drops; /* MCU frames the host bus refused, count */
    uint32_t exec_instr_max; /* most instructions of one tick (icount), count */
    uint64_t exec_instr_sum; /* ... their sum */
    uint8_t payload[EPAC_PIL_MAX_PAYLOAD]; /* the last frame's payload */
    uint8_t in[1024];      /* bytes read from the link, not yet through the receiver */
    size_t in_len;         /* ... how many */
    size_t in_pos;         /* ... the next one */
} sil_pil_t;

/** Start QEMU with the image, wait for HELLO, hand over the store (when
 *  port has one) and the settings s (every parameter; dt and node_id
 *  included) with the force limit, and wait for READY.  0; -1 with a
 *  message in err: the emulator cannot start or does not answer (*config
 *  false), or the MCU refused the settings (*config true). */
int sil_pil_open(sil_pil_t *p, const sil_pil_config_t *pc, const epac_settings_t *s,
                 float force_limit_n, const sil_port_t *port, bool *config, char *err,
                 size_t err_len);

/** One control period on the MCU (see the header comment); bus may be NULL
 *  (no frames).  *st is the drive's snapshot after the tick, *tick_status
 *  its status.  0; -1 with a message in err (the link failed). */
int sil_pil_tick(sil_pil_t *p, sil_port_t *port, sil_bus_t *bus, int ep,
                 epac_status_t *tick_status, epac_drive_status_t *st, char *err, size_t err_len);

/** The settings in force on the MCU.  0; -1 with a message in err. */
int sil_pil_settings(sil_pil_t *p, epac_settings_t *s, char *err, size_t err_len);

/** QUIT, wait for the emulator to end (then kill it), clean up.  Safe on a
 *  closed or half-opened p. */
void sil_pil_close(sil_pil_t *p);

#endif /* SIL_PIL_H */
