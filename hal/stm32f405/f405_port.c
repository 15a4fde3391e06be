/*
 * f405_port.c - the HAL contract (epac/epac_hal.h) for the STM32F405 board: the
 * drivers of f405_board.h behind the portable contract.
 *
 * epac_hal_init is called once by main, before the tick starts; every
 * other function here is called from the drive tick (TIM3 interrupt).
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include "epac/epac_pstore.h"
#include "epac/epac_hal.h"
#include "f405_board.h"
#include "f405_port.h"

f405_port_t f405_port;

epac_status_t f405_port_init(const f405_board_config_t *cfg, f405_can_ring_t *can_rx)
{
    f405_port_t *p = &f405_port;
    p->cfg = *cfg;
    p->dac_base = cfg->dac;
    p->enc_reversed = false;
    p->force_applied_n = 0.0f;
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
    p->cfg.enc = enc;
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

/* TIM2's count in the direction of positive force (the board's enc_dir). */
static uint32_t board_count(const f405_port_t *p)
{
    const uint32_t c = f405_encoder_count();
    return p->enc_reversed ? 0u - c : c;
}

epac_status_t epac_hal_encoder_velocity(float *v_m_per_s)
{
    f405_port_t *p = &f405_port;
    if (v_m_per_s == NULL) {
        return EPAC_ERR_SENSOR;
    }
    /* the stall rule judges the period just ended by the force and the
     * enable that held over it: the last DAC force, and the enable (the
     * drive switches it only with 0 N commanded) */
    return f405_enc_step(&p->enc, board_count(p), p->force_applied_n,
                         f405_amp_enabled(), v_m_per_s);
}

epac_status_t epac_hal_encoder_count(int32_t *count)
{
    if (count == NULL) {
        return EPAC_ERR_SENSOR;
    }
    *count = (int32_t)board_count(&f405_port);
    return EPAC_OK;
}

/* The board settings: the encoder's resolution (counts -> velocity) and
 * direction, the DAC's scale and zero from the amplifier's N/V and offset
 * (the port's force limit follows: what the DAC range reaches), the enable's
 * polarity.  All checked before any is put in force. */
epac_status_t epac_hal_board_configure(const epac_board_config_t *board, epac_param_id_t *bad_param)
{
    f405_port_t *p = &f405_port;
    epac_param_id_t bad = EPAC_PARAM_NONE;
    f405_dac_config_t dac_cfg;
    f405_dac_t dac;
    f405_enc_config_t enc_cfg = p->cfg.enc;
    enc_cfg.resolution_m = board->enc_res_m;
    f405_enc_t enc;
    if (f405_dac_config_for_board(&p->dac_base, board->amp_n_per_v, board->amp_offset_v,
                                  &dac_cfg) != EPAC_OK ||
        f405_dac_init(&dac, &dac_cfg) != EPAC_OK) {
        bad = (board->amp_offset_v > 0.0f && board->amp_offset_v < p->dac_base.vref_v)
                  ? EPAC_PARAM_AMP_N_PER_V : EPAC_PARAM_AMP_OFFSET_V;
    } else if (f405_enc_init(&enc, &enc_cfg) != EPAC_OK) {
        bad = EPAC_PARAM_ENC_RES;
    }
    if (bad_param != NULL) {
        *bad_param = bad;
    }
    if (bad != EPAC_PARAM_NONE) {
        return EPAC_ERR_RANGE;
    }
    p->cfg.dac = dac_cfg;
    p->dac = dac;
    p->cfg.enc = enc_cfg;
    p->enc = enc;
    p->enc_reversed = board->enc_dir < 0.0f;
    f405_dac_hw_init(dac.zero_code);     /* the stage is off: 0 N in the new scale */
    f405_amp_polarity(board->enable_active_high != 0.0f);
    p->init_error = (p->init_error == F405_INIT_DAC_CONFIG ||
                     p->init_error == F405_INIT_ENCODER_CONFIG) ? F405_INIT_OK : p->init_error;
    return EPAC_OK;
}

bool epac_hal_encoder_velocity_is_mean(void)
{
    return true;    /* TIM2's count difference over the period (f405_encoder.c) */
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

epac_status_t epac_hal_motor_enable(bool enable)
{
    f405_port_t *p = &f405_port;
    if (enable && p->init_error != F405_INIT_OK && p->init_error != F405_INIT_CAN) {
        return EPAC_ERR_ACTUATOR;   /* the amplifier scaling or the encoder is not set up */
    }
    f405_amp_enable(enable);
    p->amp_switches++;
    return EPAC_OK;
}

void epac_hal_port_status(epac_port_status_t *st)
{
    const f405_port_t *p = &f405_port;
    f405_can_status_t cs;
    f405_can_get_status(&cs);
    st->can_tec = cs.tec;
    st->can_rec = cs.rec;
    st->can_error_passive = cs.error_passive;
    st->can_bus_off = cs.bus_off;
    st->can_bus_off_count = cs.bus_off_events;
    st->can_rx_overflow = cs.rx_fifo_overruns + cs.rx_ring_overflow;
    st->tick_overruns = p->tick.overruns;
    st->clock = (p->clock.source == F405_CLK_HSE_PLL)   ? EPAC_CLOCK_CRYSTAL
                : (p->clock.source == F405_CLK_HSI_PLL) ? EPAC_CLOCK_INTERNAL_PLL
                                                        : EPAC_CLOCK_INTERNAL;
}

epac_status_t epac_hal_param_store_read(uint8_t *buf, size_t cap, size_t *len)
{
    /* the last record of the sector, valid or damaged: the drive judges it */
    const uint8_t *area = (const uint8_t *)(uintptr_t)F405_PARAM_BASE;
    size_t off = 0u;
    size_t n = 0u;
    *len = 0u;
    if (epac_pstore_locate_last(area, F405_PARAM_SIZE, &off, &n) == EPAC_ERR_EMPTY) {
        return EPAC_ERR_EMPTY;
    }
    n = (n < cap) ? n : cap;
    memcpy(buf, &area[off], n);
    *len = n;
    return EPAC_OK;
}

epac_status_t epac_hal_param_store_write(const uint8_t *rec, size_t len)
{
    if (len > F405_PARAM_SIZE) {
        return EPAC_ERR_INPUT;
    }
    const epac_status_t st = f405_flash_param_append(rec, (uint32_t)len);
    return (st == EPAC_ERR_STATE) ? EPAC_ERR_STATE : ((st == EPAC_OK) ? EPAC_OK : EPAC_ERR_INPUT);
}

_Noreturn void epac_hal_assert_failed(const char *file, int line)
{
    f405_assert_stop(file, line);
}
