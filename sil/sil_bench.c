/*
 * sil_bench.c - epac-bench: figures, not verdicts (make bench).
 *
 *  1. SIL speed: simulated seconds per wall second for the 10 s sine at
 *     1 kHz with 10 RK4 substeps and no per-tick output, over the protocol
 *     and direct (best and median of several runs; the machines are shared,
 *     so the best is the figure).
 *  2. Host nanoseconds per compensator step (epac_compensator_step_f32) on
 *     a synthetic sine, best and median of several batches, for the paper's
 *     mode (adaptive) and the robust mode.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "sil_run.h"

#define SIL_REPEATS 7
#define STEP_BATCHES 7
#define STEPS_PER_BATCH 1000000

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a;
    const double y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(void)
{
    sil_run_config_t rc;
    sil_run_config_default(&rc);
    sil_run_config_paper(&rc);   /* the paper's sine needs no limits */
    sil_scenario_t sc = {0};
    char err[256];
    if (sil_scenario_parse("sine", &sc, err, sizeof(err)) != 0) {
        fprintf(stderr, "epac-bench: %s\n", err);
        return 1;
    }
    /* over the protocol (the default: in-process master, inproc bus, drive)
     * and with the harness calling the application directly */
    static const char *const buses[2] = {"inproc", NULL};
    sil_run_result_t res;
    for (int b = 0; b < 2; b++) {
        rc.bus_spec = buses[b];
        double speed[SIL_REPEATS];
        for (int i = 0; i < SIL_REPEATS; i++) {
            const double t0 = now_s();
            if (sil_run(&rc, &sc, NULL, &res, err, sizeof(err)) != SIL_OK) {
                fprintf(stderr, "epac-bench: %s\n", err);
                return 1;
            }
            speed[i] = rc.duration_s / (now_s() - t0);
        }
        qsort(speed, SIL_REPEATS, sizeof(speed[0]), cmp_double);
        printf("SIL speed, sine 10 s, %.0f Hz, %u substeps, no trace, %s: best %.0fx real "
               "time, median %.0fx (%d runs; rms |v-vd| %.6f m/s)\n",
               rc.rate_hz, rc.world.substeps,
               buses[b] ? "over the protocol (inproc bus)" : "direct (no bus)",
               speed[SIL_REPEATS - 1], speed[SIL_REPEATS / 2], SIL_REPEATS,
               res.metrics.rms_err_m_per_s);
    }
    sil_scenario_free(&sc);

    /* the paper's mode, then the robust mode, on the same synthetic input */
    static const epac_mode_t modes[2] = {EPAC_MODE_ADAPTIVE, EPAC_MODE_ROBUST};
    static const char *const mode_names[2] = {"adaptive", "robust"};
    for (int m = 0; m < 2; m++) {
        epac_config_f32_t cfg;
        epac_config_default_f32(&cfg);
        cfg.mode = modes[m];
        epac_compensator_f32_t comp;
        if (epac_compensator_init_f32(&comp, &cfg, NULL) != EPAC_OK) {
            return 1;
        }
        double ns[STEP_BATCHES];
        volatile float sink = 0.0f;
        for (int b = 0; b < STEP_BATCHES; b++) {
            epac_compensator_reset_f32(&comp);
            const double t0 = now_s();
            for (int n = 0; n < STEPS_PER_BATCH; n++) {
                const float t = (float)(n % 6284) * 1e-3f;
                const epac_comp_in_f32_t in = {9.9f * sinf(10.0f * t), 10.0f * sinf(10.0f * t),
                                               100.0f * cosf(10.0f * t), 1e-3f};
                epac_comp_out_f32_t out;
                (void)epac_compensator_step_f32(&comp, &in, &out);
                sink += out.u_n;
            }
            ns[b] = (now_s() - t0) * 1e9 / STEPS_PER_BATCH;
        }
        qsort(ns, STEP_BATCHES, sizeof(ns[0]), cmp_double);
        printf("compensator step, mode %s (host, -O3, incl. the sinf/cosf of the synthetic "
               "input): best %.1f ns, median %.1f ns (%d x %d steps)\n",
               mode_names[m], ns[0], ns[STEP_BATCHES / 2], STEP_BATCHES, STEPS_PER_BATCH);
        (void)sink;
    }
    return 0;
}
