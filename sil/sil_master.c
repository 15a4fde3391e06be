/*
 * sil_master.c - in-process bus master (see sil_master.h).
 */
#include <string.h>
#include "epac/epac_protocol.h"
#include "epac_can.h"
#include "sil_master.h"

int sil_master_init(sil_master_t *m, sil_bus_t *bus, uint8_t node_id, double rate_hz)
{
    memset(m, 0, sizeof(*m));
    m->bus = bus;
    m->ep = sil_bus_attach(bus);
    m->node_id = node_id;
    m->period_s = 1.0 / rate_hz;
    m->next_send_s = 0.0;
    return (m->ep >= 0) ? 0 : -1;
}

static void send_frame(sil_master_t *m, const epac_can_frame_t *f)
{
    if (sil_bus_send(m->bus, m->ep, f) == 0) {
        m->sent++;
    } else {
        m->send_failures++;
    }
}

int sil_master_enable(sil_master_t *m)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = EPAC_CAN_ID(m->node_id, EPAC_CMD_COMMAND);
    f.dlc = EPAC_CAN_COMMAND_LENGTH;
    const struct epac_can_command_t cmd = {.command = EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE};
    (void)epac_can_command_pack(f.data, &cmd, sizeof(f.data));
    const uint64_t before = m->sent;
    send_frame(m, &f);
    return (m->sent > before) ? 0 : -1;
}

void sil_master_step(sil_master_t *m, double t_s, double vd_m_per_s, double vd_dot_m_per_s2)
{
    /* a 1e-9 s slack keeps n*period from missing its tick by one ulp */
    if (t_s + 1e-9 >= m->next_send_s) {
        const double vd = vd_m_per_s;
        const double vd_dot = vd_dot_m_per_s2;
        epac_can_frame_t f;
        memset(&f, 0, sizeof(f));
        f.id = EPAC_CAN_ID(m->node_id, EPAC_CMD_SET_VELOCITY);
        f.dlc = EPAC_CAN_SET_VELOCITY_LENGTH;
        const struct epac_can_set_velocity_t sv = {.vd = (float)vd, .vd_dot = (float)vd_dot};
        (void)epac_can_set_velocity_pack(f.data, &sv, sizeof(f.data));
        send_frame(m, &f);
        m->next_send_s += m->period_s;
    }
    sil_master_drain(m);
}

void sil_master_step_force(sil_master_t *m, double t_s, double f_n, double f_rate_n_per_s)
{
    if (t_s + 1e-9 >= m->next_send_s) {
        epac_can_frame_t f;
        memset(&f, 0, sizeof(f));
        f.id = EPAC_CAN_ID(m->node_id, EPAC_CMD_SET_FORCE);
        f.dlc = EPAC_CAN_SET_FORCE_LENGTH;
        const struct epac_can_set_force_t sf = {.force = (float)f_n,
                                                .force_rate = (float)f_rate_n_per_s};
        (void)epac_can_set_force_pack(f.data, &sf, sizeof(f.data));
        send_frame(m, &f);
        m->next_send_s += m->period_s;
    }
    sil_master_drain(m);
}

void sil_master_drain(sil_master_t *m)
{
    epac_can_frame_t rx;
    while (sil_bus_recv(m->bus, m->ep, &rx) == 1) {
        m->received++;
        if ((rx.id >> 5) != m->node_id) {
            continue;
        }
        const unsigned cmd = (unsigned)(rx.id & 0x1Fu);
        if (cmd == EPAC_CMD_TELEMETRY_A) {
            m->telemetry++;
        } else if (cmd == EPAC_CMD_HEARTBEAT) {
            struct epac_can_heartbeat_t hb;
            if (epac_can_heartbeat_unpack(&hb, rx.data, rx.dlc) == 0) {
                m->heartbeats++;
                m->last_state = hb.state;
                m->last_fault = hb.fault_code;
            }
        }
    }
}
