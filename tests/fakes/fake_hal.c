/* fake_hal.c - see fake_hal.h. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fake_hal.h"

fake_hal_t fake_hal;

void fake_hal_reset(void)
{
    fake_hal = (fake_hal_t){
        .velocity_m_per_s = 0.0f,
        .encoder_status = EPAC_OK,
        .motor_status = EPAC_OK,
        .force_limit_n = INFINITY,
        /* a clock that runs, as a board's free-running timer does: every
         * read is a microsecond after the one before */
        .clock_step_us = FAKE_HAL_CLOCK_STEP_US,
        .last_force_n = NAN,
        .can_tx_budget = -1,
        .port = {.clock = EPAC_CLOCK_CRYSTAL},
    };
}

void fake_hal_can_inject(const epac_can_frame_t *frame)
{
    if (fake_hal.can_rx_count >= FAKE_HAL_CAN_RX_MAX) {
        fprintf(stderr, "fake_hal: CAN receive queue full\n");
        abort();
    }
    fake_hal.can_rx[(fake_hal.can_rx_head + fake_hal.can_rx_count) % FAKE_HAL_CAN_RX_MAX] = *frame;
    fake_hal.can_rx_count++;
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

bool epac_hal_encoder_velocity_is_mean(void)
{
    return fake_hal.velocity_is_mean;
}

epac_status_t epac_hal_encoder_count(int32_t *count)
{
    fake_hal.count_reads++;
    if (fake_hal.count_status != EPAC_OK) {
        return fake_hal.count_status;
    }
    *count = fake_hal.count;
    return EPAC_OK;
}

epac_status_t epac_hal_board_configure(const epac_board_config_t *board, epac_param_id_t *bad_param)
{
    fake_hal.board_calls++;
    if (fake_hal.motor_enabled) {
        fake_hal.board_while_enabled = true;   /* the drive must never do this */
    }
    if (fake_hal.board_status != EPAC_OK) {
        if (bad_param != NULL) {
            *bad_param = fake_hal.board_bad;
        }
        return fake_hal.board_status;
    }
    fake_hal.board = *board;
    return EPAC_OK;
}

epac_status_t epac_hal_motor_force(float force_n)
{
    fake_hal.force_calls++;
    fake_hal.last_cmd_n = force_n;
    if (fake_hal.motor_status != EPAC_OK) {
        return fake_hal.motor_status;
    }
    fake_hal.last_force_n = force_n;
    return EPAC_OK;
}

epac_status_t epac_hal_motor_enable(bool enable)
{
    fake_hal.motor_enable_calls++;
    if (enable && fake_hal.motor_enable_status != EPAC_OK) {
        return fake_hal.motor_enable_status;   /* the stage stays off */
    }
    fake_hal.motor_enabled = enable;
    return EPAC_OK;
}

void epac_hal_port_status(epac_port_status_t *st)
{
    fake_hal.port_polls++;
    *st = fake_hal.port;
}

epac_status_t epac_hal_param_store_read(uint8_t *buf, size_t cap, size_t *len)
{
    fake_hal.store_reads++;
    *len = 0u;
    if (!fake_hal.store_present) {
        return EPAC_ERR_UNSUPPORTED;
    }
    if (fake_hal.store_read_status != EPAC_OK) {
        return fake_hal.store_read_status;
    }
    if (fake_hal.store_len == 0u) {
        return EPAC_ERR_EMPTY;
    }
    const size_t n = (fake_hal.store_len < cap) ? fake_hal.store_len : cap;
    memcpy(buf, fake_hal.store, n);
    *len = n;
    return EPAC_OK;
}

epac_status_t epac_hal_param_store_write(const uint8_t *rec, size_t len)
{
    if (fake_hal.motor_enabled) {
        fake_hal.store_written_enabled = true;   /* the drive must never do this */
    }
    if (!fake_hal.store_present) {
        return EPAC_ERR_UNSUPPORTED;
    }
    if (fake_hal.store_write_status != EPAC_OK) {
        return fake_hal.store_write_status;
    }
    if (len > FAKE_HAL_STORE_MAX) {
        return EPAC_ERR_INPUT;
    }
    memcpy(fake_hal.store, rec, len);
    fake_hal.store_len = len;
    fake_hal.store_writes++;
    return EPAC_OK;
}

float epac_hal_motor_force_limit_n(void)
{
    return fake_hal.force_limit_n;
}

uint32_t epac_hal_time_us(void)
{
    if (fake_hal.on_time_read != NULL) {
        fake_hal.on_time_read();
    }
    const uint32_t now = fake_hal.clock_us;
    fake_hal.clock_us += fake_hal.clock_step_us;
    return now;
}

epac_status_t epac_hal_can_send(const epac_can_frame_t *frame)
{
    if (fake_hal.can_tx_refuse > 0u) {   /* a mailbox busy for a moment */
        fake_hal.can_tx_refuse--;
        fake_hal.can_tx_busy++;
        return EPAC_ERR_BUSY;
    }
    if (fake_hal.can_tx_budget == 0) {
        fake_hal.can_tx_busy++;
        return EPAC_ERR_BUSY;
    }
    if (fake_hal.can_tx_budget > 0) {
        fake_hal.can_tx_budget--;
    }
    fake_hal.can_tx[fake_hal.can_tx_count % FAKE_HAL_CAN_TX_MAX] = *frame;
    fake_hal.can_tx_count++;
    fake_hal.can_tx_by_cmd[frame->id & 0x1Fu]++;
    return EPAC_OK;
}

epac_status_t epac_hal_can_receive(epac_can_frame_t *frame)
{
    if (fake_hal.on_can_receive != NULL) {
        fake_hal.on_can_receive();
    }
    if (fake_hal.can_rx_count == 0u) {
        return EPAC_ERR_EMPTY;
    }
    *frame = fake_hal.can_rx[fake_hal.can_rx_head];
    fake_hal.can_rx_head = (fake_hal.can_rx_head + 1u) % FAKE_HAL_CAN_RX_MAX;
    fake_hal.can_rx_count--;
    return EPAC_OK;
}

_Noreturn void epac_hal_assert_failed(const char *file, int line)
{
    fprintf(stderr, "fake_hal: firmware assertion failed at %s:%d\n", file, line);
    abort();
}
