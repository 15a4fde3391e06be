/*
 * sil_run.h - one closed-loop SIL run: the firmware application (through the
 * SIL port) against the simulated world, on a scenario, with metrics and an
 * optional per-tick trace.  Shared by epac-sil, the benchmark and the tests.
 */
#ifndef SIL_RUN_H
#define SIL_RUN_H

#include <stdint.h>
#include <stdio.h>
#include "epac/epac_drive.h"
#include "sil_bus.h"
#include "sil_metrics.h"
#include "sil_scenario.h"
#include "sil_world.h"

typedef struct {
    epac_config_f32_t fw;          /* firmware config; its dt_s is set from rate_hz */
    double rate_hz;                /* control rate, Hz; the SIL's clock runs in
                                      exact steps of 1/rate_hz (double) */
    sil_world_config_t world;      /* plant, actuator, sensor, substeps */
    sil_metrics_config_t metrics;  /* metric window */
    double duration_s;             /* simulated time, s */
    unsigned decimate;             /* trace every Nth tick, >= 1 */
    epac_drive_config_t drive;     /* node id, watchdog, heartbeat, telemetry */
    const char *bus_spec;          /* "inproc" (default), "socketcan:IFACE",
                                      "socketcand:PORT"; NULL = no bus: the
                                      harness calls the application directly */
    const char *bus_log_path;      /* candump -L log of every frame, or NULL */
    double master_rate_hz;         /* in-process master's SetVelocity rate, Hz;
                                      0 = the control rate */
} sil_run_config_t;

typedef struct {
    sil_metrics_result_t metrics;  /* tracking and estimate figures */
    epac_app_counters_t app;       /* application counters */
    epac_comp_counters_t comp;     /* compensator counters */
    uint32_t adapt_frozen;         /* anti-windup skips, count */
    uint64_t ticks;                /* control ticks run, count */
    uint64_t trace_rows;           /* rows written to the trace, count */
    double x_final_m;              /* plant position at the end, m */
    epac_drive_counters_t drive;   /* drive counters (bus runs) */
    epac_drive_state_t final_state; /* drive state at the end (bus runs) */
    epac_fault_t final_fault;      /* drive fault at the end (bus runs) */
    sil_bus_stats_t bus;           /* bus counters (bus runs) */
    uint64_t master_sent;          /* frames the in-process master sent */
    uint64_t master_received;      /* frames it received from the drive */
} sil_run_result_t;

/** Paper defaults: firmware Tables 1-2 at 1 kHz (rate_hz = 1000), matched
 *  plant, ideal sensor and actuator, 10 substeps, metrics from 1 s, 10 s, no
 *  decimation; the drive on node 1 over the inproc bus with the in-process
 *  master at the control rate, no bus log. */
void sil_run_config_default(sil_run_config_t *rc);

/** The firmware config (rc->fw with dt_s = 1/rate_hz), the world and the
 *  metrics of a run from rc.  Returns 0, or -1 with err naming the bad
 *  parameter.  (Shared by the batch and live loops.) */
int sil_run_prepare(const sil_run_config_t *rc, epac_config_f32_t *fw, sil_world_t *world,
                    sil_metrics_t *metrics, char *err, size_t err_len);

/** Write one trace.csv row (sil_trace_header's columns) for time t_s: the
 *  set-point, the world's true state, the force and the estimates.  0 or -1
 *  on a write error. */
int sil_trace_row(FILE *trace, double t_s, double vd, double vd_dot, const sil_world_t *world,
                  double u_n, const epac_comp_out_f32_t *out);

/** The exact header line of trace.csv (without newline). */
extern const char sil_trace_header[];

/** Run.  trace may be NULL (no per-tick output).  Returns 0, or -1 with a
 *  message in err (bad firmware config naming the field, bad world config,
 *  a bus that cannot be opened, a write error).
 *
 *  With a bus, per tick n at t = n dt: the master sends (Enable at t = 0,
 *  then SetVelocity(v_d(t), v̇_d(t)) at its rate), the drive ticks (it takes
 *  the frames, runs the control tick, queues telemetry and heartbeat), the
 *  master drains what the drive sent, then the world advances one period. */
int sil_run(const sil_run_config_t *rc, const sil_scenario_t *sc, FILE *trace,
            sil_run_result_t *res, char *err, size_t err_len);

#endif /* SIL_RUN_H */
