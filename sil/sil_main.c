/*
 * sil_main.c - epac-sil, the SIL harness's command line: the firmware drive
 * against the C plant, on a scenario (batch) or paced to wall time on a bus
 * (--live); writes DIR/trace.csv, DIR/summary.json and DIR/bus.log and
 * prints a short summary.  `epac-sil --help` for use.
 *
 * Exit status (sil_status_t): 0 done; 1 a file or the bus failed (no
 * outputs are left behind); 2 bad options, parameters or scenario (nothing
 * ran); 3 the run ran but the drive faulted, the simulated state went
 * non-finite or the plant hit an end stop (the outputs are complete and
 * summary.json says why).
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include "sil_cli.h"
#include "sil_live.h"
#include "sil_run.h"
#include "sil_summary.h"

#define PROG "epac-sil"

/* The options, their parsing and the checks before a run are sil_cli.c's
 * (shared with the library for Python); a bad one is printed here. */
static int fail_usage(const char *msg)
{
    fprintf(stderr, PROG ": error: %s\n(try " PROG " --help)\n", msg);
    return SIL_ERR_CONFIG;
}

/* ---- outputs: complete files or none ----------------------------------------- */

static int make_dirs(const char *path)
{
    char buf[4096];
    if (strlen(path) >= sizeof(buf)) {
        errno = ENAMETOOLONG;
        return -1;
    }
    strcpy(buf, path);
    for (char *p = buf + 1; *p != '\0'; p++) {
        if (*p == '/') {
            *p = '\0';
            if (mkdir(buf, 0777) != 0 && errno != EEXIST) {
                return -1;
            }
            *p = '/';
        }
    }
    if (mkdir(buf, 0777) != 0 && errno != EEXIST) {
        return -1;
    }
    return 0;
}

/* The run writes NAME.partial and renames it to NAME only when every output
 * is complete; a failure removes the partial files. */
enum { OUT_TRACE, OUT_BUS_LOG, OUT_SUMMARY, OUT_COUNT };
static const char *const out_names[OUT_COUNT] = {"trace.csv", "bus.log", "summary.json"};

typedef struct {
    char final[OUT_COUNT][4200];
    char partial[OUT_COUNT][4210];
} outputs_t;

static void outputs_init(outputs_t *o, const char *dir)
{
    for (int i = 0; i < OUT_COUNT; i++) {
        snprintf(o->final[i], sizeof(o->final[i]), "%s/%s", dir, out_names[i]);
        snprintf(o->partial[i], sizeof(o->partial[i]), "%s.partial", o->final[i]);
        (void)unlink(o->final[i]);     /* an old run's files would be taken for this one's */
        (void)unlink(o->partial[i]);
    }
}

static void outputs_discard(const outputs_t *o)
{
    for (int i = 0; i < OUT_COUNT; i++) {
        (void)unlink(o->partial[i]);
    }
}

static int outputs_commit(const outputs_t *o, bool with_bus_log)
{
    for (int i = 0; i < OUT_COUNT; i++) {
        if (i == OUT_BUS_LOG && !with_bus_log) {
            continue;
        }
        if (rename(o->partial[i], o->final[i]) != 0) {
            fprintf(stderr, PROG ": error: cannot rename %s: %s\n", o->partial[i], strerror(errno));
            for (int k = 0; k < i; k++) {
                (void)unlink(o->final[k]);
            }
            outputs_discard(o);
            return -1;
        }
    }
    return 0;
}

static void print_result(const sil_run_config_t *rc, const char *scenario, const char *out_dir,
                         const sil_run_result_t *res, const sil_live_result_t *live)
{
    const sil_metrics_result_t *m = &res->metrics;
    const epac_drive_status_t *d = &res->drive;
    printf("%s: %s, mode %s, %.6g s at %.6g Hz, %u substeps, %llu ticks\n", PROG, scenario,
           sil_mode_names[rc->fw.mode], (double)res->ticks / rc->rate_hz, rc->rate_hz,
           rc->world.substeps, (unsigned long long)res->ticks);
    printf("  RMS |v - vd|   %.6f m/s   (t >= %g s, %llu samples)\n", m->rms_err_m_per_s,
           rc->metrics.t_start_s, (unsigned long long)m->n_window);
    printf("  max |v - vd|   %.6f m/s\n", m->max_abs_err_m_per_s);
    printf("  RMS (z - zhat) %.6f m\n", m->rms_zerr_m);
    printf("  alpha_hat      min %.4f  max %.4f  final %.4f\n", m->alpha_min, m->alpha_max,
           m->alpha_final);
    printf("  max |u|        %.2f N\n", m->max_abs_u_n);
    printf("  faults         sensor %u  compensator %u  overspeed %u  saturations %u  "
           "adapt frozen %u\n", d->app.sensor_faults, d->app.comp_faults, d->app.overspeed,
           d->comp.saturations, d->adapt_frozen);
    if (live != NULL) {
        printf("  fault events   %llu", (unsigned long long)live->fault_events);
        const uint64_t kept = live->fault_events < SIL_LIVE_FAULT_EVENTS ? live->fault_events
                                                                         : SIL_LIVE_FAULT_EVENTS;
        for (uint64_t i = 0; i < kept; i++) {
            printf("%s %s (%s) at %.3f s", i ? "," : ":",
                   epac_drive_state_str((epac_drive_state_t)live->faults[i].state),
                   epac_drive_fault_str((epac_fault_t)live->faults[i].fault), live->faults[i].t_s);
        }
        printf("%s\n", kept < live->fault_events ? ", ..." : "");
        char by[48];
        if (live->ended_by_pid > 0) {
            snprintf(by, sizeof by, "%s from pid %d", live->ended_by, live->ended_by_pid);
        } else {
            snprintf(by, sizeof by, "%s", live->ended_by != NULL ? live->ended_by : "?");
        }
        printf("  live           %.1f s wall (ended by %s), %llu overruns, latest tick %.3f ms "
               "late, %llu stalls (%llu ticks missed, longest %.1f ms), %llu shifts (%.3f s), "
               "socket drops %llu\n",
               live->wall_s, by, (unsigned long long)live->overruns, 1e3 * live->late_max_s,
               (unsigned long long)live->stalls, (unsigned long long)live->missed_ticks,
               1e3 * live->stall_max_s, (unsigned long long)live->shifts, live->shifted_s,
               (unsigned long long)res->bus.socket_drops);
    }
    if (res->pil) {
        static const char *const clocks[] = {"HSE+PLL", "HSI+PLL", "HSI"};
        printf("  pil            emulated STM32F405 (clock %s), %llu TICKs resent, %llu frames "
               "dropped", (res->pil_mcu_clock < 3u) ? clocks[res->pil_mcu_clock] : "?",
               (unsigned long long)res->pil_resends, (unsigned long long)res->pil_bridge_drops);
        if (res->pil_exec_instr_max > 0u) {
            printf(", %.0f instructions per tick (max %u)", res->pil_exec_instr_mean,
                   res->pil_exec_instr_max);
        }
        printf("\n");
    }
    if (rc->bus_spec != NULL) {
        /* live: the masters are outside (their frames arrived over the bus) */
        printf("  bus %-9s  %llu frames (%s sent %llu, drive sent %u), drive %s, "
               "rejected %u, tx overflow %u\n", rc->bus_spec,
               (unsigned long long)(res->bus.tx_frames + res->bus.rx_frames),
               live != NULL ? "outside masters" : "master",
               (unsigned long long)(live != NULL ? res->bus.rx_frames : res->master_sent),
               d->tx_sent, epac_drive_state_str(d->state), d->rx.rx_rejected, d->tx_overflow);
    }
    if (res->status != SIL_OK || res->reason[0] != '\0') {
        printf("  outcome        %s: %s\n", sil_status_str(res->status), res->reason);
    }
    printf("  wrote %s/trace.csv (%llu rows), %s%s/summary.json\n", out_dir,
           (unsigned long long)res->trace_rows, (rc->bus_spec != NULL) ? "bus.log, " : "",
           out_dir);
}

int main(int argc, char **argv)
{
    static sil_cli_t cli;
    static char err[8192];
    if (sil_cli_parse(&cli, argc, (const char *const *)argv, err, sizeof(err)) != SIL_OK) {
        return fail_usage(err);
    }
    if (cli.help) {
        sil_cli_usage(stdout);
        return 0;
    }
    sil_scenario_t sc = {0};
    if (sil_cli_prepare(&cli, &sc, err, sizeof(err)) != SIL_OK) {
        return fail_usage(err);
    }
    sil_run_config_t rc = cli.rc;
    const char *scenario = cli.live ? "live" : cli.scenario;
    const char *out_dir = cli.out_dir;
    const uint64_t seed = cli.seed;
    const bool live = cli.live;
    const double rtf = cli.rtf;
    const double timeout_s = cli.timeout_s;
    if (make_dirs(out_dir) != 0) {
        fprintf(stderr, PROG ": error: cannot create %s: %s\n", out_dir, strerror(errno));
        sil_scenario_free(&sc);
        return SIL_ERR_IO;
    }
    static outputs_t out;
    outputs_init(&out, out_dir);
    rc.bus_log_path = (rc.bus_spec != NULL) ? out.partial[OUT_BUS_LOG] : NULL;
    FILE *trace = fopen(out.partial[OUT_TRACE], "w");
    if (trace == NULL) {
        fprintf(stderr, PROG ": error: cannot write %s: %s\n", out.partial[OUT_TRACE],
                strerror(errno));
        sil_scenario_free(&sc);
        return SIL_ERR_IO;
    }
    static char trace_buf[1 << 16];
    setvbuf(trace, trace_buf, _IOFBF, sizeof(trace_buf));
    static sil_run_result_t res;
    static sil_live_result_t live_res;
    sil_status_t st = SIL_OK;
    if (live) {
        const sil_live_config_t lc = {.run = rc, .rtf = rtf, .timeout_s = timeout_s,
                                      .keep_step = cli.keep_step};
        st = sil_live(&lc, stdout, trace, &live_res, err, sizeof(err));
        res = live_res.run;
    } else {
        st = sil_run(&rc, &sc, trace, &res, err, sizeof(err));
    }
    sil_scenario_free(&sc);
    if (fclose(trace) != 0 && (st == SIL_OK || st == SIL_ERR_FAULT)) {
        snprintf(err, sizeof(err), "cannot write %s: %s", out.partial[OUT_TRACE], strerror(errno));
        st = SIL_ERR_IO;
    }
    if (st == SIL_OK || st == SIL_ERR_FAULT) {
        /* the run ran: its summary, then every file complete at once */
        FILE *f = fopen(out.partial[OUT_SUMMARY], "w");
        const sil_summary_t sum = {scenario, &rc, seed, &res, live ? &live_res : NULL};
        const bool ok = f != NULL && sil_summary_write(f, &sum) == 0;
        if (f == NULL || fclose(f) != 0 || !ok) {
            snprintf(err, sizeof(err), "cannot write %s", out.partial[OUT_SUMMARY]);
            st = SIL_ERR_IO;
        } else if (outputs_commit(&out, rc.bus_spec != NULL) != 0) {
            return SIL_ERR_IO;
        }
    }
    if (st != SIL_OK && st != SIL_ERR_FAULT) {
        outputs_discard(&out);
        fprintf(stderr, PROG ": error: %s\n", err);
        if (st == SIL_ERR_IO) {
            fprintf(stderr, PROG ": no outputs were left in %s\n", out_dir);
        }
        return (int)st;
    }
    print_result(&rc, scenario, out_dir, &res, live ? &live_res : NULL);
    if (st == SIL_ERR_FAULT) {
        fprintf(stderr, PROG ": the run ended in a fault: %s\n", res.reason);
    }
    return (int)st;
}
