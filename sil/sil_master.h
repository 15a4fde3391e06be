/*
 * sil_master.h - the in-process bus master of batch SIL runs: it enables the
 * drive and streams the scenario's trajectory as SetVelocity frames (a force
 * scenario's as SetForce frames) over the SIL bus, so every batch run exercises the real protocol (firmware/protocol/
 * epac.dbc).  It reads back everything the drive sends and counts it.
 */
#ifndef SIL_MASTER_H
#define SIL_MASTER_H

#include <stdint.h>
#include "sil_bus.h"

typedef struct {
    sil_bus_t *bus;            /* the bus */
    int ep;                    /* the master's endpoint */
    uint8_t node_id;           /* the drive it talks to */
    double period_s;           /* SetVelocity (SetForce) period, s */
    double next_send_s;        /* time of the next SetVelocity (SetForce), s */
    uint64_t sent;             /* frames sent, count */
    uint64_t send_failures;    /* frames the bus refused, count */
    uint64_t received;         /* frames received from the drive, count */
    uint64_t telemetry;        /* TelemetryA frames received, count */
    uint64_t heartbeats;       /* Heartbeat frames received, count */
    uint8_t last_state;        /* State of the last heartbeat */
    uint8_t last_fault;        /* FaultCode of the last heartbeat */
} sil_master_t;

/** Attach to bus as a new endpoint; rate_hz is the SetVelocity rate.
 *  Returns 0, or -1 when the bus has no free endpoint. */
int sil_master_init(sil_master_t *m, sil_bus_t *bus, uint8_t node_id, double rate_hz);

/** Send the Enable command. */
int sil_master_enable(sil_master_t *m);

/** At time t_s, with the trajectory's values there (v_d [m/s], v̇_d
 *  [m/s^2]): send them when a SetVelocity is due, then drain and count what
 *  the drive sent. */
void sil_master_step(sil_master_t *m, double t_s, double vd_m_per_s, double vd_dot_m_per_s2);

/** As sil_master_step for the drive's force mode: at time t_s, send the
 *  force set-point f_n [N] and the rate [N/s] the drive is to ramp to it
 *  at (0: at once) as a SetForce when one is due (on the same schedule),
 *  then drain and count what the drive sent. */
void sil_master_step_force(sil_master_t *m, double t_s, double f_n, double f_rate_n_per_s);

/** Drain and count what the drive sent, sending nothing. */
void sil_master_drain(sil_master_t *m);

#endif /* SIL_MASTER_H */
