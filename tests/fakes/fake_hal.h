/*
 * fake_hal.h - a HAL port for unit tests of the application layer: every
 * input is a variable the test sets, every output is recorded.
 */
#ifndef FAKE_HAL_H
#define FAKE_HAL_H

#include <stdint.h>
#include "epac_hal.h"

typedef struct {
    float velocity_m_per_s;        /* what the encoder returns */
    epac_status_t encoder_status;  /* EPAC_OK or a fault to return */
    epac_status_t motor_status;    /* EPAC_OK or a refusal to return */
    float force_limit_n;           /* what epac_hal_motor_force_limit_n says */
    uint32_t clock_us;             /* current time */
    uint32_t clock_step_us;        /* added on every epac_hal_time_us call */
    float last_force_n;            /* last commanded force */
    uint32_t force_calls;          /* number of force commands */
    uint32_t encoder_calls;        /* number of encoder reads */
} fake_hal_t;

/** The fake's state; fake_hal_reset() puts it back to: v = 0, all OK, no
 *  limit (INFINITY), clock 0, step 0, nothing recorded. */
extern fake_hal_t fake_hal;
void fake_hal_reset(void);

#endif /* FAKE_HAL_H */
