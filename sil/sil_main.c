/*
 * sil_main.c - epac-sil, the SIL harness's command line: the firmware drive
 * against the C plant, on a scenario (batch) or paced to wall time on a bus
 * (--live); writes DIR/trace.csv, DIR/summary.json and DIR/bus.log and
 * prints a short summary.  `epac-sil --help` for use.
 *
 * Exit status (sil_status_t): 0 done; 1 a file or the bus failed (no
 * outputs are left behind); 2 bad options, parameters or scenario (nothing
 * ran); 3 the run ran but the drive faulted or the simulated state went
 * non-finite (the outputs are complete and summary.json says why).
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
#include "epac_can_limits.h"
#include "sil_live.h"
#include "sil_params.h"
#include "sil_plant.h"
#include "sil_run.h"
#include "sil_summary.h"

#define PROG "epac-sil"

static const char *const mode_names[EPAC_MODE_COUNT] = {"adaptive", "viscous", "none"};

/* ---- the options, in one table ------------------------------------------------ */

typedef enum {
    OPT_HELP, OPT_LIVE, OPT_SCENARIO, OPT_DURATION, OPT_RATE, OPT_SUBSTEPS, OPT_MODE, OPT_SET,
    OPT_SEED, OPT_DECIMATE, OPT_OUT, OPT_BUS, OPT_NODE, OPT_MASTER_RATE, OPT_RTF, OPT_TIMEOUT,
    OPT_PAPER, OPT_PARAM_STORE, OPT_PIL, OPT_PIL_ELF, OPT_PIL_TIMEOUT, OPT_PIL_ICOUNT,
} opt_id_t;

typedef enum { ARG_NONE, ARG_TEXT, ARG_REAL, ARG_COUNT } arg_kind_t;

typedef struct {
    const char *name;   /* "--duration" */
    opt_id_t id;
    arg_kind_t arg;     /* what its value is */
    double min, max;    /* ARG_REAL / ARG_COUNT: the accepted range */
    const char *meta;   /* value's placeholder in the help */
    const char *help;   /* help text (may span lines, each indented by the printer) */
} option_t;

static const option_t options[] = {
    {"--scenario", OPT_SCENARIO, ARG_TEXT, 0, 0, "S",
     "sine | square | step | file:PATH  (default sine)\n"
     "sine[:AMP:OMEGA]  AMP sin(OMEGA t), default 10 m/s, 10 rad/s\n"
     "square[:AMP:PERIOD]  +/-AMP, default 10 m/s, 2 s\n"
     "step[:AMP:T0]  0 then AMP from T0, default 1 m/s, 0.5 s\n"
     "file:PATH  CSV with header, columns t,vd[,vd_dot]\n"
     "|v_d| must stay within v_max and the SetVelocity range, |v_d'| too"},
    {"--duration", OPT_DURATION, ARG_REAL, 1e-9, 1e6, "S", "simulated seconds, (0, 1e6] (default 10)"},
    {"--rate", OPT_RATE, ARG_REAL, 10.0, 1e5, "HZ", "control rate, [10, 1e5] Hz (default 1000)"},
    {"--substeps", OPT_SUBSTEPS, ARG_COUNT, 1, 100000, "N",
     "RK4 substeps per control period, [1, 100000] (default 10)"},
    {"--mode", OPT_MODE, ARG_TEXT, 0, 0, "M", "adaptive | viscous | none (default adaptive)"},
    {"--paper", OPT_PAPER, ARG_NONE, 0, 0, NULL,
     "the paper's idealised drive: no force limit and no velocity\n"
     "limit (the same as --set force_max=0 --set v_max=0); without\n"
     "it the drive has a flashed drive's defaults, 500 N and 2 m/s"},
    {"--set", OPT_SET, ARG_TEXT, 0, 0, "N=V", "set a parameter (repeatable; names below)"},
    {"--param-store", OPT_PARAM_STORE, ARG_TEXT, 0, 0, "PATH",
     "the drive's parameter store is the file PATH (one\n"
     "CRC-checked record; missing = empty): at start the drive\n"
     "loads it over the settings above, all or nothing (a bad\n"
     "record leaves them in force and is reported); ParamSave\n"
     "writes it, ParamLoad reads it.  Default: no store"},
    {"--seed", OPT_SEED, ARG_COUNT, 0, 18446744073709551615.0, "N",
     "seed of the sensor noise, an integer >= 0 (default 1)"},
    {"--decimate", OPT_DECIMATE, ARG_COUNT, 1, 1e6, "N",
     "write every Nth tick to trace.csv, [1, 1000000] (default 1)"},
    {"--out", OPT_OUT, ARG_TEXT, 0, 0, "DIR", "output folder, created if missing (default epac-sil-out)"},
    {"--bus", OPT_BUS, ARG_TEXT, 0, 0, "SPEC",
     "the drive bus: inproc (default) | socketcan:IFACE |\n"
     "socketcand:PORT[,channel=NAME][,beacon=on|off] (channel\n"
     "default can0; the UDP discovery beacon to 127.0.0.1:42000,\n"
     "default on) | none (no protocol: the harness calls the\n"
     "drive's API directly); every frame goes to DIR/bus.log\n"
     "(candump -L)"},
    {"--node", OPT_NODE, ARG_COUNT, 1, 62, "N", "drive node id, [1, 62] (default 1)"},
    {"--master-rate", OPT_MASTER_RATE, ARG_REAL, 1e-3, 1e6, "HZ",
     "SetVelocity rate of the in-process master (default:\nthe control rate)"},
    {"--live", OPT_LIVE, ARG_NONE, 0, 0, NULL,
     "live mode: no scenario and no in-process master; the\n"
     "drive and plant run paced to wall time on --bus\n"
     "(socketcan:IFACE or socketcand:PORT, PORT 0 = any free)\n"
     "waiting for an outside master, until SIGINT/SIGTERM or\n"
     "--timeout; prints 'epac-sil: live on BUS node N [port P]'\n"
     "once the bus is up"},
    {"--pil", OPT_PIL, ARG_NONE, 0, 0, NULL,
     "processor in the loop: the firmware runs on an emulated\n"
     "STM32F405 (qemu-system-arm -M netduinoplus2, the image\n"
     "build/stm32f405/epac-pil.elf) in lock step with the plant;\n"
     "each tick the encoder reading and the frames for the drive\n"
     "go to the MCU, its force, status and frames come back and\n"
     "onto --bus (needs a bus); the same outputs as a SIL run"},
    {"--pil-elf", OPT_PIL_ELF, ARG_TEXT, 0, 0, "PATH", "the PIL image (default: beside this binary)"},
    {"--pil-timeout", OPT_PIL_TIMEOUT, ARG_REAL, 1.0, 1e5, "S",
     "longest wait for one answer of the MCU, wall s (default 120)"},
    {"--pil-icount", OPT_PIL_ICOUNT, ARG_NONE, 0, 0, NULL,
     "QEMU counts instructions (-icount shift=0): summary.json\n"
     "gives the instructions per tick on the MCU"},
    {"--rtf", OPT_RTF, ARG_REAL, 1e-6, 1e4, "X",
     "live: real-time factor, simulated s per wall s, (0, 1e4] (default 1)"},
    {"--timeout", OPT_TIMEOUT, ARG_REAL, 0, 1e7, "S", "live: stop after S wall seconds (default 0 = never)"},
    {"--help", OPT_HELP, ARG_NONE, 0, 0, NULL, "this text"},
};
#define N_OPTIONS (sizeof(options) / sizeof(options[0]))

static void usage(FILE *f)
{
    fprintf(f,
        "usage: " PROG " [options]\n"
        "\n"
        "Runs the epac firmware drive (float32) against the C plant model of the\n"
        "single-state elastoplastic friction (double, RK4) and writes\n"
        "DIR/trace.csv (t,vd,vd_dot,v,u,z,zhat,vhat,alpha,ahat; SI units: s, m/s,\n"
        "m/s^2, N, m; v, z, alpha are the plant's truth), DIR/summary.json and\n"
        "DIR/bus.log.\n\noptions:\n");
    for (size_t i = 0; i < N_OPTIONS; i++) {
        const option_t *o = &options[i];
        char head[40];
        snprintf(head, sizeof(head), "%s%s%s", o->name, o->meta ? " " : "", o->meta ? o->meta : "");
        fprintf(f, "  %-16s ", head);
        for (const char *c = o->help; *c != '\0'; c++) {
            fputc(*c, f);
            if (*c == '\n') {
                fprintf(f, "  %-16s ", "");
            }
        }
        fputc('\n', f);
    }
    fprintf(f,
        "\nparameters (--set NAME=VALUE): a bare model name (m, sigma0, sigma1,\n"
        "sigma2, fc, fs, vs, kba) sets the firmware's model AND the plant's (a\n"
        "matched model); plant.NAME sets the plant only (model mismatch).\n");
    for (int i = 1; i < (int)EPAC_PARAM_DRIVE_END; i++) {
        const epac_param_info_t *p = epac_param_info((epac_param_id_t)i);
        if (p != NULL) {
            fprintf(f, "  %-20s [%s] %s\n", p->name, p->unit, p->doc);
        }
    }
    for (size_t i = 0; i < sil_params_count; i++) {
        fprintf(f, "  %-20s [%s] %s\n", sil_params[i].name, sil_params[i].unit, sil_params[i].doc);
    }
    fprintf(f, "\nexit status: 0 done; 1 a file or the bus failed (no outputs left);\n"
               "2 bad options, parameters or scenario (nothing ran); 3 the run ran but\n"
               "the drive faulted or the state went non-finite (summary.json says why)\n");
}

static int fail_usage(const char *fmt, const char *a, const char *b)
{
    fprintf(stderr, PROG ": error: ");
    fprintf(stderr, fmt, a, b);
    fprintf(stderr, "\n(try " PROG " --help)\n");
    return SIL_ERR_CONFIG;
}

/* Strict number parsing: the whole string, no leading blanks, finite. */
static bool parse_double(const char *s, double *out)
{
    if (s == NULL || *s == '\0' || *s == ' ' || *s == '\t' || *s == '\n') {
        return false;
    }
    char *end = NULL;
    errno = 0;
    const double v = strtod(s, &end);
    if (errno != 0 || end == s || *end != '\0' || !isfinite(v)) {
        return false;
    }
    *out = v;
    return true;
}

/* A whole number in [lo, hi], written as digits ("1000000") or, where the
 * value is whole and below 2^53, in any float notation ("1e6"). */
static bool parse_count(const char *s, double lo, double hi, uint64_t *out)
{
    if (s == NULL || !(*s >= '0' && *s <= '9')) {
        return false;   /* no sign, no blank: " -5" must not wrap around */
    }
    char *end = NULL;
    errno = 0;
    const unsigned long long u = strtoull(s, &end, 10);
    if (errno == 0 && *end == '\0') {
        if ((double)u < lo || (double)u > hi) {
            return false;
        }
        *out = (uint64_t)u;
        return true;
    }
    double d = 0.0;
    if (!parse_double(s, &d) || d != floor(d) || d < lo || d > hi || d >= 9007199254740992.0) {
        return false;
    }
    *out = (uint64_t)d;
    return true;
}

/* Apply one NAME=VALUE; SIL_OK or SIL_ERR_CONFIG (message printed). */
static int apply_set(sil_run_config_t *rc, const char *arg)
{
    const char *eq = strchr(arg, '=');
    if (eq == NULL || eq == arg) {
        return fail_usage("--set needs NAME=VALUE, got '%s'%s", arg, "");
    }
    char name[64];
    const size_t len = (size_t)(eq - arg);
    if (len >= sizeof(name)) {
        return fail_usage("parameter name too long: '%s'%s", arg, "");
    }
    memcpy(name, arg, len);
    name[len] = '\0';
    double v = 0.0;
    if (!parse_double(eq + 1, &v)) {
        return fail_usage("--set %s: '%s' is not a finite number", name, eq + 1);
    }
    char err[256];
    if (sil_params_set(rc, name, v, err, sizeof(err)) != SIL_OK) {
        return fail_usage("%s%s", err, "");
    }
    return SIL_OK;
}

/* The scenario must fit the drive: |v_d| within v_max and the SetVelocity
 * range of the DBC, |v_d'| within its range; otherwise every frame would be
 * refused one by one.  SIL_OK or SIL_ERR_CONFIG (message printed). */
static int check_scenario(const sil_scenario_t *sc, const sil_run_config_t *rc)
{
    double vmax = 0.0;
    double amax = 0.0;
    sil_scenario_bounds(sc, &vmax, &amax);
    const double vlim = (rc->fw.v_max_m_per_s > 0.0f)
                            ? fmin((double)rc->fw.v_max_m_per_s, (double)EPAC_CAN_SET_VELOCITY_VD_MAX)
                            : (double)EPAC_CAN_SET_VELOCITY_VD_MAX;
    const double alim = (double)EPAC_CAN_SET_VELOCITY_VD_DOT_MAX;
    char a[64];
    char b[64];
    if (!(vmax <= vlim)) {
        snprintf(a, sizeof(a), "%g", vmax);
        snprintf(b, sizeof(b), "%g", vlim);
        return fail_usage("--scenario: |v_d| reaches %s m/s, beyond the drive's limit %s m/s "
                          "(v_max, and the SetVelocity range of the DBC; the paper's "
                          "runs use --paper)", a, b);
    }
    if (!(amax <= alim)) {
        snprintf(a, sizeof(a), "%g", amax);
        snprintf(b, sizeof(b), "%g", alim);
        return fail_usage("--scenario: |v_d'| reaches %s m/s^2, beyond the SetVelocity "
                          "range %s m/s^2", a, b);
    }
    return SIL_OK;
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
           mode_names[rc->fw.mode], (double)res->ticks / rc->rate_hz, rc->rate_hz,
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
        printf("  live           %.1f s wall, %llu overruns, latest tick %.3f ms late, "
               "%llu stalls (%llu ticks missed, longest %.1f ms), socket drops %llu\n",
               live->wall_s, (unsigned long long)live->overruns, 1e3 * live->late_max_s,
               (unsigned long long)live->stalls, (unsigned long long)live->missed_ticks,
               1e3 * live->stall_max_s, (unsigned long long)res->bus.socket_drops);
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
        printf("  bus %-9s  %llu frames (master sent %llu, drive sent %u), drive %s, "
               "rejected %u, tx overflow %u\n", rc->bus_spec,
               (unsigned long long)(res->bus.tx_frames + res->bus.rx_frames),
               (unsigned long long)res->master_sent, d->tx_sent, epac_drive_state_str(d->state),
               d->rx.rx_rejected, d->tx_overflow);
    }
    if (res->status != SIL_OK) {
        printf("  outcome        %s: %s\n", sil_status_str(res->status), res->reason);
    }
    printf("  wrote %s/trace.csv (%llu rows), %s%s/summary.json\n", out_dir,
           (unsigned long long)res->trace_rows, (rc->bus_spec != NULL) ? "bus.log, " : "",
           out_dir);
}

int main(int argc, char **argv)
{
    static sil_run_config_t rc;
    sil_run_config_default(&rc);
    const char *scenario = "sine";
    const char *out_dir = "epac-sil-out";
    uint64_t seed = 1u;
    rc.world.sensor.seed = seed;
    bool live = false;
    static sil_pil_config_t pil;
    sil_pil_config_default(&pil);
    bool use_pil = false;
    double rtf = 1.0;
    double timeout_s = 0.0;

    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i];
        if (strncmp(arg, "--", 2) != 0 && strcmp(arg, "-h") != 0) {
            return fail_usage("unexpected argument '%s'%s", arg, "");
        }
        /* --opt VALUE or --opt=VALUE */
        char key[32];
        const char *val = NULL;
        const char *eq = strchr(arg, '=');
        const size_t klen = (eq != NULL) ? (size_t)(eq - arg) : strlen(arg);
        if (klen >= sizeof(key)) {
            return fail_usage("unknown option '%s'%s", arg, "");
        }
        memcpy(key, arg, klen);
        key[klen] = '\0';
        const option_t *o = NULL;
        for (size_t k = 0; k < N_OPTIONS; k++) {
            if (strcmp(options[k].name, key) == 0 || (strcmp(key, "-h") == 0 && options[k].id == OPT_HELP)) {
                o = &options[k];
            }
        }
        if (o == NULL) {
            return fail_usage("unknown option '%s'%s", key, "");
        }
        if (o->arg == ARG_NONE) {
            if (eq != NULL) {
                return fail_usage("option %s takes no value%s", key, "");
            }
        } else if (eq != NULL) {
            val = eq + 1;
        } else if (i + 1 < argc) {
            val = argv[++i];
        } else {
            return fail_usage("option %s needs a value%s", key, "");
        }
        double d = 0.0;
        uint64_t u = 0u;
        if (o->arg == ARG_REAL && (!parse_double(val, &d) || d < o->min || d > o->max)) {
            return fail_usage("%s: '%s' is outside the range (see --help)", key, val);
        }
        if (o->arg == ARG_COUNT && !parse_count(val, o->min, o->max, &u)) {
            return fail_usage("%s: '%s' is not a whole number in the range (see --help)", key, val);
        }
        switch (o->id) {
        case OPT_HELP:
            usage(stdout);
            return 0;
        case OPT_LIVE:      live = true; break;
        case OPT_PAPER:     sil_run_config_paper(&rc); break;
        case OPT_SCENARIO:  scenario = val; break;
        case OPT_DURATION:  rc.duration_s = d; break;
        case OPT_RATE:
            rc.rate_hz = d;
            rc.fw.dt_s = (float)(1.0 / d);
            break;
        case OPT_SUBSTEPS:  rc.world.substeps = (unsigned)u; break;
        case OPT_MODE: {
            int m = -1;
            for (int k = 0; k < (int)EPAC_MODE_COUNT; k++) {
                if (strcmp(val, mode_names[k]) == 0) {
                    m = k;
                }
            }
            if (m < 0) {
                return fail_usage("--mode: '%s' is not adaptive, viscous or none%s", val, "");
            }
            rc.fw.mode = (epac_mode_t)m;
            break;
        }
        case OPT_SET:
            if (apply_set(&rc, val) != SIL_OK) {
                return SIL_ERR_CONFIG;
            }
            break;
        case OPT_SEED:
            seed = u;
            rc.world.sensor.seed = seed;
            break;
        case OPT_DECIMATE:  rc.decimate = (unsigned)u; break;
        case OPT_OUT:
            if (*val == '\0') {
                return fail_usage("--out needs a folder%s%s", "", "");
            }
            out_dir = val;
            break;
        case OPT_BUS:       rc.bus_spec = (strcmp(val, "none") == 0) ? NULL : val; break;
        case OPT_PARAM_STORE:
            if (*val == '\0') {
                return fail_usage("--param-store needs a file%s%s", "", "");
            }
            rc.param_store_path = val;
            break;
        case OPT_NODE:      rc.drive.node_id = (uint8_t)u; break;
        case OPT_MASTER_RATE: rc.master_rate_hz = d; break;
        case OPT_PIL:       use_pil = true; break;
        case OPT_PIL_ELF:   pil.elf = val; use_pil = true; break;
        case OPT_PIL_TIMEOUT: pil.timeout_s = d; break;
        case OPT_PIL_ICOUNT: pil.icount = true; use_pil = true; break;
        case OPT_RTF:       rtf = d; break;
        case OPT_TIMEOUT:   timeout_s = d; break;
        }
    }

    rc.pil = use_pil ? &pil : NULL;
    if (use_pil && rc.bus_spec == NULL) {
        return fail_usage("--pil needs a bus (the MCU takes CAN frames); --bus none calls the "
                          "drive's API in this process%s%s", "", "");
    }
    char err[8192];
    if (sil_run_check(&rc, err, sizeof(err)) != SIL_OK) {
        return fail_usage("%s%s", err, "");
    }
    if (live && (rc.bus_spec == NULL || strcmp(rc.bus_spec, "inproc") == 0)) {
        return fail_usage("--live needs --bus socketcan:IFACE or --bus socketcand:PORT%s%s", "", "");
    }
    sil_scenario_t sc = {0};
    if (live) {
        scenario = "live";
    } else if (sil_scenario_parse(scenario, &sc, err, sizeof(err)) != 0) {
        return fail_usage("--scenario: %s%s", err, "");
    } else if (check_scenario(&sc, &rc) != SIL_OK) {
        sil_scenario_free(&sc);
        return SIL_ERR_CONFIG;
    }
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
        const sil_live_config_t lc = {.run = rc, .rtf = rtf, .timeout_s = timeout_s};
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
