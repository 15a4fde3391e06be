/*
 * fake_hal.h - a HAL port for unit tests of the application layer: every
 * input is a variable the test sets, every output is recorded.
 */
#ifndef FAKE_HAL_H
#define FAKE_HAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "epac/epac_hal.h"

#define FAKE_HAL_CAN_RX_MAX 64u
#define FAKE_HAL_CAN_TX_MAX 512u
#define FAKE_HAL_STORE_MAX 512u
/** What every clock read adds by default: the clock runs while the firmware
 *  runs, as the STM32F405's TIM5 does (a test sets clock_step_us = 0 for a
 *  clock held still, as the SIL's). */
#define FAKE_HAL_CLOCK_STEP_US 1u

typedef struct {
    float velocity_m_per_s;        /* what the encoder returns */
    epac_status_t encoder_status;  /* EPAC_OK or a fault to return */
    epac_status_t motor_status;    /* EPAC_OK or a refusal to return */
    float force_limit_n;           /* what epac_hal_motor_force_limit_n says */
    uint32_t clock_us;             /* current time */
    uint32_t clock_step_us;        /* added on every epac_hal_time_us call */
    float last_force_n;            /* last force the "driver" accepted */
    float last_cmd_n;              /* last force the firmware commanded (accepted or not) */
    uint32_t force_calls;          /* number of force commands */
    uint32_t encoder_calls;        /* number of encoder reads */
    epac_can_frame_t can_rx[FAKE_HAL_CAN_RX_MAX]; /* frames waiting for the firmware */
    uint32_t can_rx_head;          /* next to deliver */
    uint32_t can_rx_count;         /* queued */
    epac_can_frame_t can_tx[FAKE_HAL_CAN_TX_MAX]; /* ring of the last frames sent */
    uint32_t can_tx_count;         /* frames sent in all (ring index = count % MAX) */
    uint32_t can_tx_by_cmd[32];    /* frames sent per cmd id (id & 0x1F) */
    int32_t can_tx_budget;         /* sends accepted before BUSY; < 0 = unlimited */
    uint32_t can_tx_refuse;        /* the next this many sends are refused BUSY first */
    uint32_t can_tx_busy;          /* sends refused with BUSY */
    bool velocity_is_mean;         /* what epac_hal_encoder_velocity_is_mean says */
    bool motor_enabled;            /* the power stage as the drive last set it */
    uint32_t motor_enable_calls;   /* number of epac_hal_motor_enable calls */
    epac_status_t motor_enable_status; /* what switching on returns (switching off: OK) */
    epac_port_status_t port;       /* what epac_hal_port_status reports */
    uint32_t port_polls;           /* number of epac_hal_port_status calls */
    bool store_present;            /* the port has a parameter store (false: UNSUPPORTED) */
    uint8_t store[FAKE_HAL_STORE_MAX]; /* its one record, in RAM */
    size_t store_len;              /* bytes in it, 0 = empty */
    epac_status_t store_read_status;  /* EPAC_OK, or a read failure to return */
    epac_status_t store_write_status; /* EPAC_OK, or a write failure to return */
    uint32_t store_reads;          /* number of reads */
    uint32_t store_writes;         /* number of writes that stored a record */
    bool store_written_enabled;    /* a write came while the power stage was on */
    int32_t count;                 /* what epac_hal_encoder_count returns */
    epac_status_t count_status;    /* EPAC_OK, EPAC_ERR_UNSUPPORTED or a failure */
    uint32_t count_reads;          /* number of epac_hal_encoder_count calls */
    epac_board_config_t board;     /* the board settings last put in force */
    epac_status_t board_status;    /* what epac_hal_board_configure returns */
    epac_param_id_t board_bad;     /* ... and the setting it names on a refusal */
    uint32_t board_calls;          /* number of epac_hal_board_configure calls */
    bool board_while_enabled;      /* a board change came with the stage on */
    void (*on_can_receive)(void);  /* called at every epac_hal_can_receive, before
                                      it hands a frame over (NULL: none) */
    void (*on_time_read)(void);    /* called at every epac_hal_time_us (NULL: none) */
} fake_hal_t;

/** The fake's state; fake_hal_reset() puts it back to: v = 0, all OK, no
 *  limit (INFINITY), clock 0, step FAKE_HAL_CLOCK_STEP_US, nothing recorded, the power stage
 *  off, the port's status nominal, no parameter store (store_present). */
extern fake_hal_t fake_hal;
void fake_hal_reset(void);

/** Queue a frame for epac_hal_can_receive (fails the test run if full). */
void fake_hal_can_inject(const epac_can_frame_t *frame);

#endif /* FAKE_HAL_H */
