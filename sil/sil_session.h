/*
 * sil_session.h - one SIL session, the fixture that the batch run
 * (sil_run.c) and the live loop (sil_live.c) share: the world, the SIL port
 * of the HAL, the firmware drive, the bus (optional), the metrics and the
 * trace.  One step is one control period:
 *
 *   bus pump -> drive tick (the HAL reads the sensor, the drive commands a
 *   force) -> bus pump -> the drive's status snapshot -> metrics and trace on
 *   the plant's truth at t -> the world advances one period with the force
 *   the port received.
 *
 * The harness touches the firmware only through the HAL (the port) and the
 * drive's public API (epac_drive.h): it reads what it reports in the status
 * snapshot, and checks every tick that the force the drive reports is the
 * force the port applied.
 *
 * The firmware target, chosen at open (rc->pil): the drive here, whose HAL
 * calls go to the SIL port; or the PIL image on the emulated MCU
 * (sil_pil.h), whose HAL the host serves through the same port (the sensor
 * sampled, the force and the power stage applied) with the frames bridged
 * to the same bus endpoint.  Everything else in the step is the same.
 */
#ifndef SIL_SESSION_H
#define SIL_SESSION_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include "epac/epac_node.h"
#include "sil_bus.h"
#include "sil_metrics.h"
#include "sil_pil.h"
#include "sil_port.h"
#include "sil_run.h"
#include "sil_world.h"

typedef struct {
    const sil_run_config_t *rc;    /* the run's config (not owned) */
    double dt_s;                   /* control period, s (exactly 1/rate_hz) */
    sil_world_t world;             /* plant, actuator, sensor */
    sil_port_t port;               /* the HAL's SIL port */
    sil_metrics_t metrics;         /* tracking figures */
    sil_bus_t *bus;                /* the bus, or NULL */
    epac_node_t node;              /* the firmware (the local target): the drive,
                                      its protocol and transmit queue */
    epac_drive_config_t dcfg;      /* the drive's settings at init: rc->drive with
                                      the world's sensor mapped onto the board's
                                      (sil_port_map_board) */
    sil_pil_t pil;                 /* the PIL target's link */
    bool on_pil;                   /* the target is the emulated MCU */
    epac_drive_status_t status;    /* the snapshot of the last step */
    epac_settings_t settings_start; /* parameters in force after init */
    FILE *trace;                   /* trace.csv, or NULL */
    uint64_t ticks;                /* steps run, count */
    uint64_t skipped;              /* periods the plant ran without a firmware tick
                                      (live stalls, sil_session_skip), count */
    uint64_t trace_rows;           /* rows written, count */
    uint64_t report_mismatch;      /* steps whose reported force != the applied one */
    uint64_t model_bad_ticks;      /* steps whose status had the model monitor's flag */
    double first_fault_t_s;        /* first step in FAULT or QUICK_STOP_ACTIVE, s; NAN if none */
    bool nonfinite;                /* the plant's state became non-finite */
} sil_session_t;

/** Open a session for rc (checked with sil_run_check first): the world, the
 *  metrics, the bus (rc->bus_spec, its log), the port bound to the HAL, the
 *  drive initialised (disabled), the trace header written.  SIL_OK, or
 *  SIL_ERR_CONFIG / SIL_ERR_IO with a message in err (nothing left open). */
sil_status_t sil_session_open(sil_session_t *s, const sil_run_config_t *rc, FILE *trace,
                              char *err, size_t err_len);

/**
 * One control period at t = (ticks + skipped) * dt (see the header comment).  vd_ref,
 * vd_dot_ref: the reference for the metrics and the trace (the scenario's,
 * in a batch run); NAN = the set-point the drive reports it used.
 * time_since_edge_s: for the metrics' edge window (INFINITY: none).
 * Metrics count only ticks in OPERATION_ENABLED.  Returns SIL_OK,
 * SIL_ERR_IO (trace write) or SIL_ERR_FAULT (the world refused to advance:
 * its state is non-finite).
 */
sil_status_t sil_session_step(sil_session_t *s, double vd_ref, double vd_dot_ref,
                              double time_since_edge_s, char *err, size_t err_len);

/** The host fell behind (live mode): n periods pass for the plant with the
 *  force held and the clock running, but no firmware tick, as on a real MCU
 *  whose control loop missed them; no metrics or trace rows for them.
 *  SIL_OK or SIL_ERR_FAULT (non-finite state). */
sil_status_t sil_session_skip(sil_session_t *s, uint64_t n, char *err, size_t err_len);

/** Simulated time of the next step, s. */
double sil_session_time_s(const sil_session_t *s);

/** Collect the result (the drive's snapshot, the settings at start and end,
 *  the metrics, the bus counters), close the bus and unbind the port. */
void sil_session_close(sil_session_t *s, sil_run_result_t *res);

#endif /* SIL_SESSION_H */
