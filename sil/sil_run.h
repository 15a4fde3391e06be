/*
 * sil_run.h - one closed-loop SIL run: the firmware application (through the
 * SIL port) against the simulated world, on a scenario, with metrics and an
 * optional per-tick trace.  Shared by epac-sil, the benchmark and the tests.
 */
#ifndef SIL_RUN_H
#define SIL_RUN_H

#include <stdint.h>
#include <stdio.h>
#include "epac/epac_app.h"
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
} sil_run_config_t;

typedef struct {
    sil_metrics_result_t metrics;  /* tracking and estimate figures */
    epac_app_counters_t app;       /* application counters */
    epac_comp_counters_t comp;     /* compensator counters */
    uint32_t adapt_frozen;         /* anti-windup skips, count */
    uint64_t ticks;                /* control ticks run, count */
    uint64_t trace_rows;           /* rows written to the trace, count */
    double x_final_m;              /* plant position at the end, m */
} sil_run_result_t;

/** Paper defaults: firmware Tables 1-2 at 1 kHz (rate_hz = 1000), matched plant, ideal sensor
 *  and actuator, 10 substeps, metrics from 1 s, 10 s, no decimation. */
void sil_run_config_default(sil_run_config_t *rc);

/** The exact header line of trace.csv (without newline). */
extern const char sil_trace_header[];

/** Run.  trace may be NULL (no per-tick output).  Returns 0, or -1 with a
 *  message in err (bad firmware config naming the field, bad world config,
 *  a write error). */
int sil_run(const sil_run_config_t *rc, const sil_scenario_t *sc, FILE *trace,
            sil_run_result_t *res, char *err, size_t err_len);

#endif /* SIL_RUN_H */
