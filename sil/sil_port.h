/*
 * sil_port.h - the host SIL's implementation of the HAL (hal/epac_hal.h),
 * symmetric in its two directions: the encoder velocity is read from the
 * simulated world's sensor, and the force the firmware commands is held by
 * the port and applied to the world when the port advances it one period.
 * The microsecond clock is simulated time (so runs are deterministic).  The
 * firmware cannot tell it from a board; the harness never carries the force
 * itself.
 *
 * The HAL is a set of free functions, so the port serves one bound context
 * at a time: sil_port_bind() it before the firmware is initialised.
 */
#ifndef SIL_PORT_H
#define SIL_PORT_H

#include <stdint.h>
#include "sil_bus.h"
#include "sil_world.h"

typedef struct {
    sil_world_t *world;        /* the plant, actuator and sensor */
    double u_cmd_n;            /* force the firmware commanded last, held, N */
    uint64_t time_us;          /* simulated clock, us */
    uint32_t encoder_faults_to_inject; /* next N encoder reads fail (tests) */
    uint32_t force_commands;   /* number of epac_hal_motor_force calls, count */
    sil_bus_t *bus;            /* the CAN bus, or NULL (no bus attached) */
    int bus_ep;                /* the drive's endpoint on bus */
} sil_port_t;

/** Make ctx the context behind the HAL functions (NULL unbinds). */
void sil_port_bind(sil_port_t *ctx);

/** One control period of dt_s: the world advances with the held force, then
 *  the clock.  0, or -1 when the world refuses (non-finite state or force;
 *  then neither moves). */
int sil_port_advance(sil_port_t *ctx, double dt_s);

#endif /* SIL_PORT_H */
