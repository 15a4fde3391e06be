/*
 * sil_run.h - a SIL run's configuration, result and status, and the batch
 * run: the firmware drive (through the SIL port) against the simulated world
 * on a scenario, with metrics and an optional per-tick trace.  Shared by
 * epac-sil, the benchmark and the tests; the loop body is the session step
 * (sil_session.h), which the live loop (sil_live.h) shares.
 */
#ifndef SIL_RUN_H
#define SIL_RUN_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include "epac/epac_drive.h"
#include "sil_bus.h"
#include "sil_metrics.h"
#include "sil_pil.h"
#include "sil_scenario.h"
#include "sil_world.h"

/** Outcome of a run; the numbers are epac-sil's exit codes. */
typedef enum {
    SIL_OK = 0,            /**< done, the drive never faulted, the state stayed finite */
    SIL_ERR_IO = 1,        /**< a file or the bus could not be opened or written */
    SIL_ERR_CONFIG = 2,    /**< a bad option, parameter or scenario (nothing ran) */
    SIL_ERR_FAULT = 3,     /**< the run ended, but the drive faulted (or was stopped by
                                an emergency stop), the simulated state went non-finite,
                                or the plant hit an end stop (plant.travel) */
} sil_status_t;

/** The number of trace columns (sil_trace_header's). */
#define SIL_TRACE_COLUMNS 11

/** A trace row handed to a caller in memory (sil_run_config_t.trace_sink):
 *  the columns of sil_trace_header in order, as the doubles that trace.csv
 *  prints (t with %.6f, the others with %.9g).  Returns 0, or -1 to stop the
 *  run with SIL_ERR_IO. */
typedef int (*sil_trace_sink_t)(void *ctx, const double row[SIL_TRACE_COLUMNS]);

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
                                      harness calls the drive's API directly */
    const char *bus_log_path;      /* candump -L log of every frame, or NULL */
    double master_rate_hz;         /* SetVelocity rate of the in-process master
                                      (or of the direct calls without a bus), Hz;
                                      0 = the control rate */
    sil_trace_sink_t trace_sink;   /* gets every row the trace file would get (the
                                      same decimation), with or without a trace
                                      file; NULL = none (the Python binding's hook) */
    void *trace_sink_ctx;          /* trace_sink's first argument */
    const char *param_store_path;  /* the parameter store's file (sil_port.h), or
                                      NULL: the port has no store */
    const sil_pil_config_t *pil;   /* the firmware target: NULL = the drive here,
                                      through the SIL port; else the PIL image on
                                      the emulated MCU (sil_pil.h; needs a bus) */
} sil_run_config_t;

typedef struct {
    sil_status_t status;           /* outcome */
    char reason[160];              /* why, when status != SIL_OK (also in summary.json) */
    double first_fault_t_s;        /* simulated time the drive first left OperationEnabled
                                      for Fault or QuickStop, s; NAN if never */
    sil_metrics_result_t metrics;  /* tracking and estimate figures */
    epac_drive_status_t drive;     /* the drive's status snapshot at the end */
    epac_settings_t settings_start; /* parameters in force at the start */
    epac_settings_t settings_end;  /* parameters in force at the end (after any CAN write) */
    uint64_t ticks;                /* control ticks run, count */
    uint64_t trace_rows;           /* rows written to the trace, count */
    uint64_t report_mismatch;      /* ticks where the force the drive reported differed
                                      from the force the port applied, count (must be 0) */
    uint64_t model_bad_ticks;      /* ticks whose status reported the model bad (the robust
                                      mode's model monitor, FlagModelBad), count */
    double x_final_m;              /* plant position at the end, m */
    uint64_t end_stop_hits;        /* the plant's entries into contact with an end stop,
                                      count (sil_plant_rk4_step; 0 without plant.travel) */
    double first_end_stop_t_s;     /* simulated time of the first hit, s; NAN if none */
    sil_bus_stats_t bus;           /* bus counters (bus runs) */
    size_t n_clients;              /* socketcand: client records below, count */
    sil_bus_client_stats_t clients[SIL_BUS_CLIENT_RECORDS]; /* socketcand: per client */
    uint64_t master_sent;          /* frames the in-process master sent */
    uint64_t master_received;      /* frames it received from the drive */
    uint32_t store_writes;         /* records the port wrote to the store's file */
    bool pil;                      /* the firmware ran on the emulated MCU */
    uint64_t pil_resends;          /* TICKs sent again after a NAK */
    uint64_t pil_bridge_drops;     /* MCU frames the host bus refused */
    uint32_t pil_exec_instr_max;   /* most instructions in one tick (--pil-icount), else 0 */
    double pil_exec_instr_mean;    /* their mean */
    uint8_t pil_mcu_clock;         /* the clock the MCU came up on (f405_clk_source_t) */
} sil_run_result_t;

/** Paper defaults: firmware Tables 1-2 at 1 kHz (rate_hz = 1000), matched
 *  plant, ideal sensor and actuator, 10 substeps, metrics from 1 s, 10 s, no
 *  decimation; the drive on node 1 over the inproc bus with the in-process
 *  master at the control rate, no bus log. */
void sil_run_config_default(sil_run_config_t *rc);

/** The paper's idealised drive: no force limit, no velocity limit (the
 *  firmware's defaults are a flashed drive's: 500 N, 2 m/s).  epac-sil
 *  --paper; the reference runs and tests call it explicitly. */
void sil_run_config_paper(sil_run_config_t *rc);

/** Check a run config before anything runs: the firmware's parameters (the
 *  drive's own validation, epac_settings_validate, with dt = 1/rate_hz),
 *  the world's, the metrics', duration, rate, decimation.  SIL_OK, or
 *  SIL_ERR_CONFIG with a message in err naming the parameter. */
sil_status_t sil_run_check(const sil_run_config_t *rc, char *err, size_t err_len);

/** The drive's refusal of a configuration as text: "invalid firmware
 *  parameter 'gamma': unstable (gamma < 62.5 s/m^2: the sampled adaptation
 *  loop)", the bound being the one epac_settings_check names (the same the
 *  drive sends in ParamRefusal).  Into err (err_len bytes). */
void sil_param_fault_text(epac_status_t st, const epac_param_fault_t *f, char *err,
                          size_t err_len);

/** The exact header line of trace.csv (without newline). */
extern const char sil_trace_header[];

/** Run a batch.  trace may be NULL (no per-tick output).  The scenario must
 *  fit the protocol (sil_scenario_check).  Returns SIL_OK, SIL_ERR_CONFIG or
 *  SIL_ERR_IO with a message in err (nothing meaningful ran), or
 *  SIL_ERR_FAULT with res->reason (the run ran; res holds its figures).
 *
 *  With a bus, per tick n at t = n dt: the master sends (Enable at t = 0,
 *  then SetVelocity(v_d(t), v̇_d(t)) at its rate), then the session step
 *  (sil_session_step).  Without a bus the same values go to the drive's API
 *  (epac_drive_command, epac_drive_set_velocity) directly. */
sil_status_t sil_run(const sil_run_config_t *rc, const sil_scenario_t *sc, FILE *trace,
                     sil_run_result_t *res, char *err, size_t err_len);

#endif /* SIL_RUN_H */
