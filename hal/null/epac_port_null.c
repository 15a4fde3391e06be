/*
 * epac_port_null.c - the HAL answered from plain variables (see
 * epac_port_null.h).
 */
#include <math.h>
#include "epac_port_null.h"

epac_port_null_t epac_port_null;

void epac_port_null_frames(const epac_can_frame_t *rx, size_t n)
{
    epac_port_null.rx = rx;
    epac_port_null.n_rx = n;
    epac_port_null.rx_next = 0u;
    epac_port_null.n_tx = 0u;
}

epac_status_t epac_hal_init(void)
{
    return EPAC_OK;
}

epac_status_t epac_hal_encoder_velocity(float *v_m_per_s)
{
    *v_m_per_s = epac_port_null.v_m_per_s;
    return EPAC_OK;
}

bool epac_hal_encoder_velocity_is_mean(void)
{
    return false;   /* the velocity given is a sample */
}

epac_status_t epac_hal_encoder_count(int32_t *count)
{
    (void)count;
    return EPAC_ERR_UNSUPPORTED;   /* velocities only: no position */
}

epac_status_t epac_hal_board_configure(const epac_board_config_t *board,
                                       epac_param_id_t *bad_param)
{
    (void)board;   /* nothing to configure: every setting is taken */
    if (bad_param != NULL) {
        *bad_param = EPAC_PARAM_NONE;
    }
    return EPAC_OK;
}

epac_status_t epac_hal_motor_force(float force_n)
{
    if (!isfinite(force_n)) {
        epac_port_null.force_n = 0.0f;
        return EPAC_ERR_ACTUATOR;
    }
    epac_port_null.force_n = force_n;
    return EPAC_OK;
}

float epac_hal_motor_force_limit_n(void)
{
    return INFINITY;
}

epac_status_t epac_hal_motor_enable(bool enable)
{
    (void)enable;
    return EPAC_OK;
}

void epac_hal_port_status(epac_port_status_t *st)
{
    *st = (epac_port_status_t){.clock = EPAC_CLOCK_CRYSTAL};
}

epac_status_t epac_hal_param_store_read(uint8_t *buf, size_t cap, size_t *len)
{
    (void)buf;
    (void)cap;
    *len = 0u;
    return EPAC_ERR_UNSUPPORTED;
}

epac_status_t epac_hal_param_store_write(const uint8_t *rec, size_t len)
{
    (void)rec;
    (void)len;
    return EPAC_ERR_UNSUPPORTED;
}

uint32_t epac_hal_time_us(void)
{
    return epac_port_null.time_us;
}

epac_status_t epac_hal_can_send(const epac_can_frame_t *frame)
{
    epac_port_null_t *p = &epac_port_null;
    if (p->tx != NULL) {
        if (p->n_tx >= p->tx_cap) {
            return EPAC_ERR_BUSY;
        }
        p->tx[p->n_tx] = *frame;
    }
    p->n_tx++;
    return EPAC_OK;
}

epac_status_t epac_hal_can_receive(epac_can_frame_t *frame)
{
    epac_port_null_t *p = &epac_port_null;
    if (p->rx_next >= p->n_rx) {
        return EPAC_ERR_EMPTY;
    }
    *frame = p->rx[p->rx_next++];
    return EPAC_OK;
}
