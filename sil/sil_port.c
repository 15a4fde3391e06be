/*
 * sil_port.c - HAL port for the host SIL (see sil_port.h).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "epac_hal.h"
#include "sil_port.h"

static sil_port_t *bound_port;

void sil_port_bind(sil_port_t *ctx)
{
    bound_port = ctx;
}

int sil_port_advance(sil_port_t *ctx, double dt_s)
{
    if (sil_world_advance(ctx->world, ctx->u_cmd_n, dt_s) != 0) {
        return -1;
    }
    ctx->time_us += (uint64_t)llround(dt_s * 1.0e6);
    return 0;
}

epac_status_t epac_hal_init(void)
{
    return (bound_port != NULL && bound_port->world != NULL) ? EPAC_OK : EPAC_ERR_STATE;
}

epac_status_t epac_hal_encoder_velocity(float *v_m_per_s)
{
    if (bound_port == NULL || bound_port->world == NULL || v_m_per_s == NULL) {
        return EPAC_ERR_SENSOR;
    }
    if (bound_port->encoder_faults_to_inject > 0u) {
        bound_port->encoder_faults_to_inject--;
        return EPAC_ERR_SENSOR;
    }
    const double v = sil_world_measure(bound_port->world);
    if (!isfinite(v)) {
        return EPAC_ERR_SENSOR;
    }
    *v_m_per_s = (float)v;
    return EPAC_OK;
}

epac_status_t epac_hal_motor_force(float force_n)
{
    if (bound_port == NULL || !isfinite(force_n)) {
        return EPAC_ERR_ACTUATOR;
    }
    bound_port->u_cmd_n = (double)force_n;   /* held; the world's actuator clips */
    bound_port->force_commands++;
    return EPAC_OK;
}

float epac_hal_motor_force_limit_n(void)
{
    if (bound_port != NULL && bound_port->world != NULL &&
        bound_port->world->cfg.actuator.force_max_n > 0.0) {
        return (float)bound_port->world->cfg.actuator.force_max_n;
    }
    return INFINITY;
}

uint32_t epac_hal_time_us(void)
{
    return (bound_port != NULL) ? (uint32_t)(bound_port->time_us & 0xFFFFFFFFu) : 0u;
}

/* The CAN half of the contract: the drive's endpoint on the SIL bus
 * (sil_bus.h).  Without a bus nothing can be sent (busy) and nothing
 * arrives (empty). */
epac_status_t epac_hal_can_send(const epac_can_frame_t *frame)
{
    if (bound_port == NULL || bound_port->bus == NULL || frame == NULL) {
        return EPAC_ERR_BUSY;
    }
    return (sil_bus_send(bound_port->bus, bound_port->bus_ep, frame) == 0) ? EPAC_OK
                                                                          : EPAC_ERR_BUSY;
}

epac_status_t epac_hal_can_receive(epac_can_frame_t *frame)
{
    if (bound_port == NULL || bound_port->bus == NULL || frame == NULL) {
        return EPAC_ERR_EMPTY;
    }
    return (sil_bus_recv(bound_port->bus, bound_port->bus_ep, frame) == 1) ? EPAC_OK
                                                                          : EPAC_ERR_EMPTY;
}

_Noreturn void epac_hal_assert_failed(const char *file, int line)
{
    fprintf(stderr, "epac: firmware assertion failed at %s:%d\n", file, line);
    abort();
}
