/*
 * sil_port.h - the host SIL's implementation of the HAL (firmware/include/epac/epac_hal.h),
 * symmetric in its two directions: the encoder velocity is read from the
 * simulated world's sensor, and the force the firmware commands is held by
 * the port and applied to the world when the port advances it one period.
 * The microsecond clock is simulated time (so runs are deterministic).  The
 * power stage's enable gates the force; the port's status is nominal (no
 * CAN errors, the host's clock) except for the control periods a live run
 * missed; the parameter store is a file (or none).  The firmware cannot
 * tell it from a board; the harness never carries the force itself.
 *
 * The HAL is a set of free functions, so the port serves one bound context
 * at a time: sil_port_bind() it before the firmware is initialised.
 */
#ifndef SIL_PORT_H
#define SIL_PORT_H

#include <stdbool.h>
#include <stdint.h>
#include "epac/epac_hal.h"
#include "sil_bus.h"
#include "sil_world.h"

typedef struct {
    sil_world_t *world;        /* the plant, actuator and sensor */
    double u_cmd_n;            /* force the firmware commanded last, held, N */
    bool motor_enabled;        /* the power stage as the firmware set it; off, the
                                  world gets 0 N whatever the command */
    uint32_t motor_enable_calls; /* number of epac_hal_motor_enable calls, count */
    uint64_t time_us;          /* simulated clock, us */
    uint32_t encoder_faults_to_inject; /* next N encoder reads fail (tests) */
    uint32_t force_commands;   /* number of epac_hal_motor_force calls, count */
    sil_bus_t *bus;            /* the CAN bus, or NULL (no bus attached) */
    int bus_ep;                /* the drive's endpoint on bus */
    const char *store_path;    /* the parameter store's file, or NULL: no store */
    uint32_t store_writes;     /* records written to it, count */
    uint64_t tick_overruns;    /* control periods the firmware missed (live stalls),
                                  reported as the port's tick overruns */
    epac_board_config_t board; /* the board settings the firmware put in force
                                  (epac_hal_board_configure): the encoder's
                                  resolution and direction and the amplifier's
                                  scale, offset and enable polarity the drive
                                  believes in, against the world's own: the
                                  sensor's resolution (sensor.res, or enc_res
                                  for the ideal sensor), direction +1, and the
                                  board's default amplifier */
} sil_port_t;

/** A port on world with nothing commanded, the power stage off, no bus, no
 *  store, and the board's default settings mapped onto the world
 *  (sil_port_map_board) until the firmware configures its own. */
void sil_port_init(sil_port_t *ctx, sil_world_t *world);

/** Make ctx the context behind the HAL functions (NULL unbinds). */
void sil_port_bind(sil_port_t *ctx);

/** One control period of dt_s: the world advances with the held force (0 N
 *  while the power stage is off), then the clock.  0, or -1 when the world
 *  refuses (non-finite state or force; then neither moves). */
int sil_port_advance(sil_port_t *ctx, double dt_s);

/** The two halves of the port's motion I/O, for a firmware that does not
 *  call the HAL in this process (the PIL target, sil_pil.h): the sensor
 *  sampled once per period exactly as epac_hal_encoder_velocity samples it
 *  (EPAC_ERR_SENSOR when the read fails), and a force command and power
 *  stage state taken as the HAL's would take them. */
epac_status_t sil_port_sample_encoder(sil_port_t *ctx, float *v_m_per_s);
/** The encoder's count as the board's settings read it (epac_hal_encoder_count):
 *  floor(x / physical resolution) times enc_dir, modulo 2^32. */
epac_status_t sil_port_sample_count(const sil_port_t *ctx, int32_t *count);
/** The SIL's sensor maps onto the board settings: enc_res = the sensor's
 *  resolution when it has one (the other settings stay as given).  For the
 *  drive's config before its init. */
void sil_port_map_board(const sil_world_config_t *w, epac_board_config_t *b);
/** What that velocity is (epac_hal_encoder_velocity_is_mean): the sensor
 *  model's incremental encoder (resolution > 0) differences counts, a mean
 *  over the period; the ideal sensor gives the plant's velocity now.  False
 *  without a world. */
bool sil_port_velocity_is_mean(const sil_port_t *ctx);
epac_status_t sil_port_command(sil_port_t *ctx, float force_n, bool motor_enabled);

/** The parameter store's file (PATH of epac-sil --param-store): one record
 *  (epac/epac_pstore.h), replaced whole on a write (written to PATH.tmp,
 *  then renamed).  A missing or empty file is an empty store.  The same
 *  semantics as epac_hal_param_store_read/_write, for ctx->store_path. */
epac_status_t sil_port_store_read(const sil_port_t *ctx, uint8_t *buf, size_t cap, size_t *len);
epac_status_t sil_port_store_write(sil_port_t *ctx, const uint8_t *rec, size_t len);

/** The write without the port's own refusal while the power stage is on:
 *  for a firmware whose port made that check itself (the PIL image). */
epac_status_t sil_port_store_put(sil_port_t *ctx, const uint8_t *rec, size_t len);

#endif /* SIL_PORT_H */
