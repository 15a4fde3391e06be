/* fake_hal.c - see fake_hal.h. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "fake_hal.h"

fake_hal_t fake_hal;

void fake_hal_reset(void)
{
    fake_hal = (fake_hal_t){
        .velocity_m_per_s = 0.0f,
        .encoder_status = EPAC_OK,
        .motor_status = EPAC_OK,
        .force_limit_n = INFINITY,
        .last_force_n = NAN,
    };
}

epac_status_t epac_hal_init(void)
{
    return EPAC_OK;
}

epac_status_t epac_hal_encoder_velocity(float *v_m_per_s)
{
    fake_hal.encoder_calls++;
    if (fake_hal.encoder_status != EPAC_OK) {
        return fake_hal.encoder_status;
    }
    *v_m_per_s = fake_hal.velocity_m_per_s;
    return EPAC_OK;
}

epac_status_t epac_hal_motor_force(float force_n)
{
    fake_hal.force_calls++;
    if (fake_hal.motor_status != EPAC_OK) {
        return fake_hal.motor_status;
    }
    fake_hal.last_force_n = force_n;
    return EPAC_OK;
}

float epac_hal_motor_force_limit_n(void)
{
    return fake_hal.force_limit_n;
}

uint32_t epac_hal_time_us(void)
{
    const uint32_t now = fake_hal.clock_us;
    fake_hal.clock_us += fake_hal.clock_step_us;
    return now;
}

epac_status_t epac_hal_can_send(const epac_can_frame_t *frame)
{
    (void)frame;
    return EPAC_ERR_BUSY;
}

epac_status_t epac_hal_can_receive(epac_can_frame_t *frame)
{
    (void)frame;
    return EPAC_ERR_EMPTY;
}

_Noreturn void epac_hal_assert_failed(const char *file, int line)
{
    fprintf(stderr, "fake_hal: firmware assertion failed at %s:%d\n", file, line);
    abort();
}
