/*
 * epac_port_null.h - a port with no hardware behind it: the HAL of
 * firmware/include/epac/epac_hal.h answered from plain variables.  For
 * programs that drive the core themselves and read what it did: the MCU
 * instruction bench (hal/stm32f405/bench/) and the PIL replay tool
 * (tests/tools/pil_replay.c).  The caller sets the encoder velocity, the
 * clock and the frames for the drive before each tick and reads the force
 * and the frames sent after it.  No encoder count (the position is
 * unknown), no parameter store, no force limit of its own, the crystal
 * clock.  epac_hal_assert_failed is the program's own (semihosting on the
 * MCU, stderr on the host).
 */
#ifndef EPAC_PORT_NULL_H
#define EPAC_PORT_NULL_H

#include <stddef.h>
#include <stdint.h>
#include "epac/epac_hal.h"

typedef struct {
    float v_m_per_s;               /**< what epac_hal_encoder_velocity returns [m/s] */
    uint32_t time_us;              /**< what epac_hal_time_us returns [us] */
    float force_n;                 /**< the last force commanded [N] (a non-finite one
                                        is refused and leaves 0) */
    const epac_can_frame_t *rx;    /**< frames for the drive, handed over in order */
    size_t n_rx;                   /**< how many rx holds */
    size_t rx_next;                /**< the next one to hand over */
    epac_can_frame_t *tx;          /**< where sent frames go (NULL: counted only) */
    size_t tx_cap;                 /**< room in tx; a send beyond it is EPAC_ERR_BUSY */
    size_t n_tx;                   /**< frames sent since the caller last cleared it */
} epac_port_null_t;

/** The port's one instance (a port's state is its own; the core never
 *  sees it). */
extern epac_port_null_t epac_port_null;

/** Frames for the next ticks: rx[0..n) from the first; the sent count
 *  cleared. */
void epac_port_null_frames(const epac_can_frame_t *rx, size_t n);

#endif /* EPAC_PORT_NULL_H */
