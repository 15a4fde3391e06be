/*
 * pil_replay.c - the host twin of the PIL image's tick, for
 * tests/qemu/pil_test.py: the same portable firmware compiled for the host,
 * behind the null port (hal/null/epac_port_null.h: time and velocity from
 * the input, ideal actuator, up to EPAC_PIL_MAX_CAN frames sent per tick,
 * the PIL port's semantics).  It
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
#include "epac/epac_node.h"
#include "epac/epac_hal.h"
#include "null/epac_port_null.h"

#define MAX_CAN 8u

/* the null port (hal/null/epac_port_null.h) answers the HAL from these */
static epac_can_frame_t rx[MAX_CAN];
static epac_can_frame_t tx[MAX_CAN];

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
    static epac_node_t n;
    epac_port_null.tx = tx;
    epac_port_null.tx_cap = MAX_CAN;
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
    if (epac_node_init(&n, &s.comp, &s.drive, &bad) != EPAC_OK) {
        fprintf(stderr, "pil_replay: drive init failed\n");
        return 2;
    }
    char line[4096];
    unsigned lineno = 0u;
    while (fgets(line, sizeof(line), stdin) != NULL) {
        lineno++;
        char *p = line;
        char *end = NULL;
        epac_port_null.time_us = (uint32_t)strtoul(p, &end, 10);
        p = end;
        const uint32_t vb = (uint32_t)strtoul(p, &end, 16);
        p = end;
        memcpy(&epac_port_null.v_m_per_s, &vb, sizeof(epac_port_null.v_m_per_s));
        const unsigned n_rx = (unsigned)strtoul(p, &end, 10);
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
        epac_port_null_frames(rx, n_rx);
        const epac_status_t st = epac_node_tick(&n);
        epac_drive_status_t ds;
        epac_node_status(&n, &ds);
        printf("%d %d %d %08x %08x %08x %08x %u", (int)st, (int)ds.state, (int)ds.fault,
               (unsigned)bits(epac_port_null.force_n), (unsigned)bits(ds.zhat_m),
               (unsigned)bits(ds.vhat_m_per_s), (unsigned)bits(ds.alpha_hat),
               (unsigned)epac_port_null.n_tx);
        for (size_t i = 0; i < epac_port_null.n_tx; i++) {
            printf(" %x %u ", (unsigned)tx[i].id, (unsigned)tx[i].dlc);
            for (unsigned k = 0; k < 8u; k++) {
                printf("%02x", tx[i].data[k]);
            }
        }
        printf("\n");
    }
    return 0;
}
