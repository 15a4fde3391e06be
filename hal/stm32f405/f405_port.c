/*
 * f405_port.c - part 1 of hal/epac_hal.h for the STM32F405 board: the
 * drivers of f405_board.h behind the portable contract.
 *
 * epac_hal_init is called once by main, before the tick starts; every
 * other function here is called from the drive tick (TIM3 interrupt).
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include "epac_hal.h"
#include "f405_board.h"
#include "f405_port.h"

f405_port_t f405_port;

epac_status_t f405_port_init(const f405_board_config_t *cfg, f405_can_ring_t *can_rx)
{
    f405_port_t *p = &f405_port;
    p->cfg = *cfg;
    p->force_applied_n = 0.0f;
    p->amp_was_enabled = false;
    f405_clock_init(&p->clock);
    f405_debug_freeze();
    f405_gpio_init();
    epac_status_t st = f405_dac_init(&p->dac, &cfg->dac);
    f405_dac_hw_init((st == EPAC_OK) ? p->dac.zero_code : (uint16_t)f405_dac_zero_code);
    if (st != EPAC_OK) {
        p->init_error = F405_INIT_DAC_CONFIG;
        return st;
    }
    f405_enc_config_t enc = cfg->enc;
    enc.dt_s = 1.0f / (float)cfg->ctrl_rate_hz;
    st = f405_enc_init(&p->enc, &enc);
    if (st != EPAC_OK) {
        p->init_error = F405_INIT_ENCODER_CONFIG;
        return st;
    }
    f405_encoder_timer_init();
    f405_us_clock_init(p->clock.tim_apb1_hz);
    if (f405_can_init(p->clock.pclk1_hz, cfg->node_id, can_rx) != EPAC_OK) {
        p->init_error = F405_INIT_CAN;   /* reported; the drive runs without a bus */
    }
    return EPAC_OK;
}

epac_status_t epac_hal_init(void)
{
    f405_board_config_t cfg;
    f405_board_config_default(&cfg);
    return f405_port_init(&cfg, &f405_can_rx);
}

epac_status_t epac_hal_encoder_velocity(float *v_m_per_s)
{
    f405_port_t *p = &f405_port;
    if (v_m_per_s == NULL) {
        return EPAC_ERR_SENSOR;
    }
    return f405_enc_step(&p->enc, f405_encoder_count(), p->force_applied_n,
                         p->amp_was_enabled, v_m_per_s);
}

epac_status_t epac_hal_motor_force(float force_n)
{
    f405_port_t *p = &f405_port;
    uint16_t code = 0u;
    bool clipped = false;
    const epac_status_t st = f405_dac_code(&p->dac, force_n, &code, &clipped);
    f405_dac_write(code);
    p->force_applied_n = (st == EPAC_OK) ? f405_dac_force_of_code(&p->dac, code) : 0.0f;
    if (clipped) {
        p->force_clips++;
    }
    return st;
}

float epac_hal_motor_force_limit_n(void)
{
    return f405_port.dac.force_limit_n;
}

uint32_t epac_hal_time_us(void)
{
    return F405_TIM5->CNT;
}

epac_status_t epac_hal_can_send(const epac_can_frame_t *frame)
{
    return f405_can_send(frame);
}

epac_status_t epac_hal_can_receive(epac_can_frame_t *frame)
{
    return f405_can_receive(frame);
}

_Noreturn void epac_hal_assert_failed(const char *file, int line)
{
    f405_assert_stop(file, line);
}

void f405_port_after_tick(bool drive_enabled)
{
    f405_port_t *p = &f405_port;
    f405_amp_enable(drive_enabled);
    /* the encoder's stall rule judges the coming period by this state */
    p->amp_was_enabled = drive_enabled;
}
