/*
 * pil_replay.c - the host twin of the PIL image's tick, for
 * tests/qemu/pil_test.py: the same portable firmware compiled for the host,
 * behind a HAL with the PIL port's semantics (time and velocity from the
 * input, ideal actuator, up to EPAC_PIL_MAX_CAN frames sent per tick).  It
 * reads one tick per line and prints what the PIL REPLY carries, so the
 * test can hold the emulated MCU to the host bit for bit.
 *
 * usage: pil_replay [NAME=VALUE ...]   the settings on the firmware's
 *        defaults, as the PIL image's SETUP puts them (the paper's drive:
 *        force_max=0 v_max=0); no parameter store, the port's status nominal.
 * input line:  time_us v_bits(hex) n_rx {id(hex) dlc flags(hex) data(16 hex)}...
 * output line: status state fault u zhat vhat ahat (f32 bits, hex) n_tx {id dlc data}...
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "epac/epac_drive.h"
#include "epac/epac_hal.h"

#define MAX_CAN 8u

static uint32_t now_us;
static float vel;
static float force;
static epac_can_frame_t rx[MAX_CAN];
static unsigned n_rx;
static unsigned rx_next;
static epac_can_frame_t tx[MAX_CAN];
static unsigned n_tx;

epac_status_t epac_hal_init(void) { return EPAC_OK; }
epac_status_t epac_hal_encoder_velocity(float *v) { *v = vel; return EPAC_OK; }
bool epac_hal_encoder_velocity_is_mean(void) { return false; }
/* pil_replay: the TICK lines carry no count (as pil_test.py sends velocities) */
epac_status_t epac_hal_encoder_count(int32_t *count) { (void)count; return EPAC_ERR_UNSUPPORTED; }
epac_status_t epac_hal_board_configure(const epac_board_config_t *board, epac_param_id_t *bad)
{
    (void)board;
    if (bad != NULL) {
        *bad = EPAC_PARAM_NONE;
    }
    return EPAC_OK;
}
epac_status_t epac_hal_motor_force(float f)
{
    if (!isfinite(f)) {
        force = 0.0f;
        return EPAC_ERR_ACTUATOR;
    }
    force = f;
    return EPAC_OK;
}
float epac_hal_motor_force_limit_n(void) { return INFINITY; }
epac_status_t epac_hal_motor_enable(bool enable) { (void)enable; return EPAC_OK; }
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
uint32_t epac_hal_time_us(void) { return now_us; }
epac_status_t epac_hal_can_send(const epac_can_frame_t *f)
{
    if (n_tx >= MAX_CAN) {
        return EPAC_ERR_BUSY;
    }
    tx[n_tx++] = *f;
    return EPAC_OK;
}
epac_status_t epac_hal_can_receive(epac_can_frame_t *f)
{
    if (rx_next >= n_rx) {
        return EPAC_ERR_EMPTY;
    }
    *f = rx[rx_next++];
    return EPAC_OK;
}
_Noreturn void epac_hal_assert_failed(const char *file, int line)
{
    fprintf(stderr, "pil_replay: assert %s:%d\n", file, line);
    exit(3);
}

static uint32_t bits(float f)
{
    uint32_t b;
    memcpy(&b, &f, sizeof(b));
    return b;
}

int main(int argc, char **argv)
{
    static epac_drive_t d;
    epac_settings_t s;
    epac_settings_default(&s);
    for (int i = 1; i < argc; i++) {
        char name[64];
        float value = 0.0f;
        if (sscanf(argv[i], "%63[^=]=%f", name, &value) != 2 ||
            epac_settings_set(&s, epac_param_find(name), value) != EPAC_OK) {
            fprintf(stderr, "pil_replay: bad setting '%s'\n", argv[i]);
            return 2;
        }
    }
    epac_param_id_t bad = EPAC_PARAM_NONE;
    if (epac_drive_init(&d, &s.comp, &s.drive, &bad) != EPAC_OK) {
        fprintf(stderr, "pil_replay: drive init failed\n");
        return 2;
    }
    char line[4096];
    unsigned lineno = 0u;
    while (fgets(line, sizeof(line), stdin) != NULL) {
        lineno++;
        char *p = line;
        char *end = NULL;
        now_us = (uint32_t)strtoul(p, &end, 10);
        p = end;
        const uint32_t vb = (uint32_t)strtoul(p, &end, 16);
        p = end;
        memcpy(&vel, &vb, sizeof(vel));
        n_rx = (unsigned)strtoul(p, &end, 10);
        p = end;
        if (end == NULL || n_rx > MAX_CAN) {
            fprintf(stderr, "pil_replay: stdin:%u: bad line\n", lineno);
            return 2;
        }
        for (unsigned i = 0; i < n_rx; i++) {
            memset(&rx[i], 0, sizeof(rx[i]));
            rx[i].id = (uint32_t)strtoul(p, &end, 16);
            p = end;
            rx[i].dlc = (uint8_t)strtoul(p, &end, 10);
            p = end;
            rx[i].flags = (uint8_t)strtoul(p, &end, 16);
            p = end;
            while (*p == ' ') {
                p++;
            }
            for (unsigned k = 0; k < 8u; k++) {
                unsigned byte = 0u;
                if (sscanf(p + 2u * k, "%2x", &byte) != 1) {
                    fprintf(stderr, "pil_replay: stdin:%u: bad frame data\n", lineno);
                    return 2;
                }
                rx[i].data[k] = (uint8_t)byte;
            }
            p += 16;
        }
        rx_next = 0u;
        n_tx = 0u;
        const epac_status_t st = epac_drive_tick(&d);
        epac_drive_status_t ds;
        epac_drive_status(&d, &ds);
        printf("%d %d %d %08x %08x %08x %08x %u", (int)st, (int)ds.state, (int)ds.fault,
               (unsigned)bits(force), (unsigned)bits(ds.zhat_m), (unsigned)bits(ds.vhat_m_per_s),
               (unsigned)bits(ds.alpha_hat), n_tx);
        for (unsigned i = 0; i < n_tx; i++) {
            printf(" %x %u ", (unsigned)tx[i].id, (unsigned)tx[i].dlc);
            for (unsigned k = 0; k < 8u; k++) {
                printf("%02x", tx[i].data[k]);
            }
        }
        printf("\n");
    }
    return 0;
}
