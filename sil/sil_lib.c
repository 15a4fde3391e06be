/*
 * sil_lib.c - the SIL as a shared library for Python (see sil_lib.h).
 */
#define _POSIX_C_SOURCE 200809L
#include <stdatomic.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sil_cli.h"
#include "sil_lib.h"
#include "sil_run.h"
#include "sil_summary.h"

/* The last run's results (process-global, like the HAL port). */
static char *summary_text;         /* summary.json's text, or NULL */
static double *trace_rows;         /* rows of SIL_TRACE_COLUMNS doubles, or NULL */
static uint64_t trace_n;           /* rows held, count */
static uint64_t trace_cap;         /* rows room, count */
static atomic_flag busy = ATOMIC_FLAG_INIT;   /* a call is running */

int sil_lib_abi_version(void)
{
    return SIL_LIB_ABI_VERSION;
}

const char *sil_lib_trace_header(void)
{
    return sil_trace_header;
}

void sil_lib_release(void)
{
    free(summary_text);
    summary_text = NULL;
    free(trace_rows);
    trace_rows = NULL;
    trace_n = 0u;
    trace_cap = 0u;
}

const char *sil_lib_summary(void)
{
    return summary_text;
}

const double *sil_lib_trace(uint64_t *rows)
{
    if (rows != NULL) {
        *rows = (trace_rows != NULL) ? trace_n : 0u;
    }
    return trace_rows;
}

/* The trace sink (sil_run_config_t.trace_sink): append the row, growing the
 * buffer by doubling; -1 (the run stops with SIL_ERR_IO) when out of memory. */
static int keep_row(void *ctx, const double row[SIL_TRACE_COLUMNS])
{
    (void)ctx;
    if (trace_n == trace_cap) {
        const uint64_t cap = (trace_cap > 0u) ? 2u * trace_cap : 1024u;
        if (cap > SIZE_MAX / (SIL_TRACE_COLUMNS * sizeof(double))) {
            return -1;
        }
        double *p = realloc(trace_rows, (size_t)cap * SIL_TRACE_COLUMNS * sizeof(double));
        if (p == NULL) {
            return -1;
        }
        trace_rows = p;
        trace_cap = cap;
    }
    memcpy(&trace_rows[trace_n * SIL_TRACE_COLUMNS], row, SIL_TRACE_COLUMNS * sizeof(double));
    trace_n++;
    return 0;
}

/* epac-sil's parse and checks, refusing what only the command line does. */
static sil_status_t prepare(sil_cli_t *cli, sil_scenario_t *sc, int argc,
                            const char *const *argv, char *err, size_t err_len)
{
    if (argc < 1 || argv == NULL) {
        snprintf(err, err_len, "no argument list (argv[0] is the program)");
        return SIL_ERR_CONFIG;
    }
    for (int i = 0; i < argc; i++) {
        if (argv[i] == NULL) {
            snprintf(err, err_len, "argument %d is NULL", i);
            return SIL_ERR_CONFIG;
        }
    }
    sil_status_t st = sil_cli_parse(cli, argc, argv, err, err_len);
    if (st != SIL_OK) {
        return st;
    }
    if (cli->help || cli->live || cli->out_given) {
        snprintf(err, err_len, "%s is epac-sil's (the library runs batch runs and writes no files)",
                 cli->help ? "--help" : (cli->live ? "--live" : "--out"));
        return SIL_ERR_CONFIG;
    }
    return sil_cli_prepare(cli, sc, err, err_len);
}

int sil_lib_check(int argc, const char *const *argv, char *err, size_t err_len)
{
    static sil_cli_t cli;   /* guarded by busy */
    if (atomic_flag_test_and_set(&busy)) {
        snprintf(err, err_len, "the SIL is running another simulation in this process "
                 "(one at a time: the HAL port is process-global)");
        return SIL_ERR_IO;
    }
    sil_scenario_t sc = {0};
    const sil_status_t st = prepare(&cli, &sc, argc, argv, err, err_len);
    sil_scenario_free(&sc);
    atomic_flag_clear(&busy);
    return (int)st;
}

int sil_lib_run(int argc, const char *const *argv, int with_trace, char *err, size_t err_len)
{
    static sil_cli_t cli;          /* guarded by busy */
    static sil_run_result_t res;
    if (atomic_flag_test_and_set(&busy)) {
        snprintf(err, err_len, "the SIL is running another simulation in this process "
                 "(one at a time: the HAL port is process-global)");
        return SIL_ERR_IO;
    }
    sil_lib_release();
    sil_scenario_t sc = {0};
    sil_status_t st = prepare(&cli, &sc, argc, argv, err, err_len);
    if (st == SIL_OK) {
        sil_run_config_t rc = cli.rc;
        rc.bus_log_path = NULL;
        rc.trace_sink = with_trace ? keep_row : NULL;
        rc.trace_sink_ctx = NULL;
        st = sil_run(&rc, &sc, NULL, &res, err, err_len);
        if (st == SIL_OK || st == SIL_ERR_FAULT) {
            /* the run ran: its summary.json, as epac-sil writes it */
            char *text = NULL;
            size_t len = 0u;
            FILE *f = open_memstream(&text, &len);
            const sil_summary_t sum = {cli.scenario, &rc, cli.seed, &res, NULL};
            const bool ok = f != NULL && sil_summary_write(f, &sum) == 0;
            if (f == NULL || fclose(f) != 0 || !ok) {
                free(text);
                snprintf(err, err_len, "cannot write the summary (out of memory)");
                st = SIL_ERR_IO;
            } else {
                summary_text = text;
            }
        }
        if (st != SIL_OK && st != SIL_ERR_FAULT) {
            sil_lib_release();
        }
    }
    sil_scenario_free(&sc);
    atomic_flag_clear(&busy);
    return (int)st;
}
