/*
 * sil_cli.c - epac-sil's options (see sil_cli.h): one table, the parser, the
 * usage text and the checks before a run.  Moved here from sil_main.c as it
 * was, so that the shared library parses the same argument lists.
 */
#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "epac_can_limits.h"
#include "sil_cli.h"
#include "sil_socketcand_proto.h"
#include "sil_params.h"

#define PROG "epac-sil"

/* One name per epac_mode_t, in its order: a new mode needs its name here
 * (a missing one would be a NULL that --mode compares against). */
const char *const sil_mode_names[] = {"adaptive", "viscous", "none", "robust", "pi", "force"};
_Static_assert(sizeof(sil_mode_names) / sizeof(sil_mode_names[0]) == EPAC_MODE_COUNT,
               "sil_mode_names needs one name per epac_mode_t");

/* ---- the options, in one table ------------------------------------------------ */

typedef enum {
    OPT_HELP, OPT_LIVE, OPT_SCENARIO, OPT_DURATION, OPT_RATE, OPT_SUBSTEPS, OPT_MODE, OPT_SET,
    OPT_SEED, OPT_DECIMATE, OPT_OUT, OPT_BUS, OPT_NODE, OPT_MASTER_RATE, OPT_RTF, OPT_TIMEOUT,
    OPT_KEEP_STEP,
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
     "|v_d| must stay within v_max and the SetVelocity range, |v_d'| too\n"
     "force:PATH  CSV with header, columns t,f [s, N]: a force\n"
     "set-point, linear between rows, sent as SetForce; only\n"
     "with --mode force, which needs it"},
    {"--duration", OPT_DURATION, ARG_REAL, 1e-9, 1e6, "S", "simulated seconds, (0, 1e6] (default 10)"},
    {"--rate", OPT_RATE, ARG_REAL, 10.0, 1e5, "HZ", "control rate, [10, 1e5] Hz (default 1000)"},
    {"--substeps", OPT_SUBSTEPS, ARG_COUNT, 1, 100000, "N",
     "RK4 substeps per control period, [1, 100000] (default 10)"},
    {"--mode", OPT_MODE, ARG_TEXT, 0, 0, "M",
     "adaptive | viscous | none | robust | pi | force (default\n"
     "adaptive); force: the force set-point of --scenario force:PATH"},
    {"--paper", OPT_PAPER, ARG_NONE, 0, 0, NULL,
     "the paper's idealised drive: no force, velocity or set-point\n"
     "acceleration limit and stops that cut at once (the same as\n"
     "--set force_max=0 --set v_max=0 --set a_max=0 --set stop_cat=0);\n"
     "without it the drive has a flashed drive's defaults, 500 N,\n"
     "2 m/s, 20 m/s^2, stops that decelerate first"},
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
     "SetVelocity (SetForce) rate of the in-process master\n(default: the control rate)"},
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
     "(the default, kept for scripts) QEMU counts instructions\n"
     "(-icount shift=0): the MCU's clock runs with its\n"
     "instructions, and summary.json gives the instructions per tick"},
    {"--rtf", OPT_RTF, ARG_REAL, 1e-6, 1e4, "X",
     "live: real-time factor, simulated s per wall s, (0, 1e4] (default 1)"},
    {"--timeout", OPT_TIMEOUT, ARG_REAL, 0, 1e7, "S", "live: stop after S wall seconds (default 0 = never)"},
    {"--keep-step", OPT_KEEP_STEP, ARG_NONE, 0, 0, NULL,
     "live: a host that falls behind runs late instead of\n"
     "stalling the drive (the plant and the drive keep in step;\n"
     "summary.json live.shifts counts it)"},
    {"--help", OPT_HELP, ARG_NONE, 0, 0, NULL, "this text"},
};
#define N_OPTIONS (sizeof(options) / sizeof(options[0]))

void sil_cli_usage(FILE *f)
{
    fprintf(f,
        "usage: " PROG " [options]\n"
        "\n"
        "Runs the epac firmware drive (float32) against the C plant model of the\n"
        "single-state elastoplastic friction (double, RK4) and writes\n"
        "DIR/trace.csv (t,vd,vd_dot,v,u,z,zhat,vhat,alpha,ahat,x_m; SI units: s,\n"
        "m/s, m/s^2, N, m; v, z, alpha, x_m are the plant's truth), DIR/summary.json\n"
        "and DIR/bus.log.\n\noptions:\n");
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
               "the drive faulted, the state went non-finite or the plant hit an end\n"
               "stop (summary.json says why)\n");
}

/* The message of a bad option into err (epac-sil prints it); SIL_ERR_CONFIG. */
static sil_status_t fail_usage(char *err, size_t err_len, const char *fmt, const char *a,
                               const char *b)
{
    snprintf(err, err_len, fmt, a, b);
    return SIL_ERR_CONFIG;
}

/* Is spec a --bus spec of the documented forms (the usage text)?  A spec
 * that is not is a bad option (exit 2); one of these forms that cannot be
 * opened (no such interface, the port taken) is the bus's failure (exit 1). */
static bool bus_spec_ok(const char *spec)
{
    if (strcmp(spec, "inproc") == 0) {
        return true;
    }
    if (strncmp(spec, "socketcan:", 10) == 0) {
        const size_t n = strlen(spec + 10);
        return n >= 1u && n <= 15u && strcspn(spec + 10, ", \t") == n; /* IFNAMSIZ - 1 */
    }
    if (strncmp(spec, "socketcand:", 11) != 0) {
        return false;
    }
    const char *p = spec + 11;
    const size_t digits = strspn(p, "0123456789");
    if (digits < 1u || digits > 5u || strtoul(p, NULL, 10) > 65535ul) {
        return false;
    }
    for (p += digits; *p == ','; ) {
        const char *item = p + 1;
        const size_t len = strcspn(item, ",");
        char name[SIL_SCD_CHANNEL_MAX + 1u];
        if (strncmp(item, "channel=", 8) == 0 && len > 8u && len - 8u <= SIL_SCD_CHANNEL_MAX) {
            memcpy(name, item + 8, len - 8u);
            name[len - 8u] = '\0';
            if (!sil_scd_channel_is_valid(name)) {
                return false;
            }
        } else if (!((len == 9u && strncmp(item, "beacon=on", 9) == 0) ||
                     (len == 10u && strncmp(item, "beacon=off", 10) == 0))) {
            return false;
        }
        p = item + len;
    }
    return *p == '\0';
}

bool sil_cli_parse_double(const char *s, double *out)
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
    if (!sil_cli_parse_double(s, &d) || d != floor(d) || d < lo || d > hi || d >= 9007199254740992.0) {
        return false;
    }
    *out = (uint64_t)d;
    return true;
}

/* Apply one NAME=VALUE; SIL_OK or SIL_ERR_CONFIG (message in err). */
static sil_status_t apply_set(sil_run_config_t *rc, const char *arg, char *err, size_t err_len)
{
    const char *eq = strchr(arg, '=');
    if (eq == NULL || eq == arg) {
        return fail_usage(err, err_len, "--set needs NAME=VALUE, got '%s'%s", arg, "");
    }
    char name[64];
    const size_t len = (size_t)(eq - arg);
    if (len >= sizeof(name)) {
        return fail_usage(err, err_len, "parameter name too long: '%s'%s", arg, "");
    }
    memcpy(name, arg, len);
    name[len] = '\0';
    double v = 0.0;
    if (!sil_cli_parse_double(eq + 1, &v)) {
        return fail_usage(err, err_len, "--set %s: '%s' is not a finite number", name, eq + 1);
    }
    return sil_params_set(rc, name, v, err, err_len);
}

/* The scenario must fit the drive: |v_d| within v_max and the SetVelocity
 * range of the DBC, |v_d'| within its range; otherwise every frame would be
 * refused one by one.  SIL_OK or SIL_ERR_CONFIG (message in err). */
static sil_status_t check_scenario(const sil_scenario_t *sc, const sil_run_config_t *rc,
                                   char *err, size_t err_len)
{
    double vmax = 0.0;
    double amax = 0.0;
    sil_scenario_bounds(sc, &vmax, &amax);
    const bool force_mode = rc->fw.mode == EPAC_MODE_FORCE;
    if (sil_scenario_is_force(sc) != force_mode) {
        return fail_usage(err, err_len, "--scenario: %s%s", force_mode
                          ? "--mode force takes a force set-point, --scenario force:PATH"
                          : "a force scenario (force:PATH) needs --mode force", "");
    }
    if (force_mode) {
        if (vmax <= (double)EPAC_CAN_SET_FORCE_FORCE_MAX) {
            return SIL_OK;
        }
        char f[64];
        char fm[64];
        snprintf(f, sizeof(f), "%g", vmax);
        snprintf(fm, sizeof(fm), "%g", (double)EPAC_CAN_SET_FORCE_FORCE_MAX);
        return fail_usage(err, err_len, "--scenario: |f| reaches %s N, beyond the SetForce "
                          "range of the DBC, %s N", f, fm);
    }
    const double vlim = (rc->fw.v_max_m_per_s > 0.0f)
                            ? fmin((double)rc->fw.v_max_m_per_s, (double)EPAC_CAN_SET_VELOCITY_VD_MAX)
                            : (double)EPAC_CAN_SET_VELOCITY_VD_MAX;
    const double alim = (double)EPAC_CAN_SET_VELOCITY_VD_DOT_MAX;
    char a[64];
    char b[64];
    if (!(vmax <= vlim)) {
        snprintf(a, sizeof(a), "%g", vmax);
        snprintf(b, sizeof(b), "%g", vlim);
        return fail_usage(err, err_len, "--scenario: |v_d| reaches %s m/s, beyond the drive's limit %s m/s "
                          "(v_max, and the SetVelocity range of the DBC; the paper's "
                          "runs use --paper)", a, b);
    }
    if (!(amax <= alim)) {
        snprintf(a, sizeof(a), "%g", amax);
        snprintf(b, sizeof(b), "%g", alim);
        return fail_usage(err, err_len, "--scenario: |v_d'| reaches %s m/s^2, beyond the SetVelocity "
                          "range %s m/s^2", a, b);
    }
    return SIL_OK;
}

sil_status_t sil_cli_parse(sil_cli_t *cli, int argc, const char *const *argv, char *err,
                           size_t err_len)
{
    memset(cli, 0, sizeof(*cli));
    sil_run_config_t *rc = &cli->rc;
    sil_run_config_default(rc);
    cli->scenario = "sine";
    cli->out_dir = "epac-sil-out";
    cli->seed = 1u;
    rc->world.sensor.seed = cli->seed;
    cli->rtf = 1.0;
    cli->timeout_s = 0.0;
    sil_pil_config_default(&cli->pil);

    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i];
        if (strncmp(arg, "--", 2) != 0 && strcmp(arg, "-h") != 0) {
            return fail_usage(err, err_len, "unexpected argument '%s'%s", arg, "");
        }
        /* --opt VALUE or --opt=VALUE */
        char key[32];
        const char *val = NULL;
        const char *eq = strchr(arg, '=');
        const size_t klen = (eq != NULL) ? (size_t)(eq - arg) : strlen(arg);
        if (klen >= sizeof(key)) {
            return fail_usage(err, err_len, "unknown option '%s'%s", arg, "");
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
            return fail_usage(err, err_len, "unknown option '%s'%s", key, "");
        }
        if (o->arg == ARG_NONE) {
            if (eq != NULL) {
                return fail_usage(err, err_len, "option %s takes no value%s", key, "");
            }
        } else if (eq != NULL) {
            val = eq + 1;
        } else if (i + 1 < argc) {
            val = argv[++i];
        } else {
            return fail_usage(err, err_len, "option %s needs a value%s", key, "");
        }
        double d = 0.0;
        uint64_t u = 0u;
        if (o->arg == ARG_REAL && (!sil_cli_parse_double(val, &d) || d < o->min || d > o->max)) {
            return fail_usage(err, err_len, "%s: '%s' is outside the range (see --help)", key, val);
        }
        if (o->arg == ARG_COUNT && !parse_count(val, o->min, o->max, &u)) {
            return fail_usage(err, err_len, "%s: '%s' is not a whole number in the range (see --help)", key, val);
        }
        switch (o->id) {
        case OPT_HELP:      cli->help = true; return SIL_OK;
        case OPT_LIVE:      cli->live = true; break;
        case OPT_PAPER:     sil_run_config_paper(rc); break;
        case OPT_SCENARIO:  cli->scenario = val; break;
        case OPT_DURATION:  rc->duration_s = d; break;
        case OPT_RATE:
            rc->rate_hz = d;
            rc->fw.dt_s = (float)(1.0 / d);
            break;
        case OPT_SUBSTEPS:  rc->world.substeps = (unsigned)u; break;
        case OPT_MODE: {
            int m = -1;
            for (int k = 0; k < (int)EPAC_MODE_COUNT; k++) {
                if (strcmp(val, sil_mode_names[k]) == 0) {
                    m = k;
                }
            }
            if (m < 0) {
                return fail_usage(err, err_len, "--mode: '%s' is not adaptive, viscous, none, robust, pi or force%s",
                                  val, "");
            }
            rc->fw.mode = (epac_mode_t)m;
            break;
        }
        case OPT_SET:
            if (apply_set(rc, val, err, err_len) != SIL_OK) {
                return SIL_ERR_CONFIG;
            }
            break;
        case OPT_SEED:
            cli->seed = u;
            rc->world.sensor.seed = u;
            break;
        case OPT_DECIMATE:  rc->decimate = (unsigned)u; break;
        case OPT_OUT:
            if (*val == '\0') {
                return fail_usage(err, err_len, "--out needs a folder%s%s", "", "");
            }
            cli->out_dir = val;
            cli->out_given = true;
            break;
        case OPT_BUS:
            if (strcmp(val, "none") != 0 && !bus_spec_ok(val)) {
                return fail_usage(err, err_len, "--bus: '%s' is not inproc, none, socketcan:IFACE or "
                                  "socketcand:PORT[,channel=NAME][,beacon=on|off] (PORT 0..65535)%s",
                                  val, "");
            }
            rc->bus_spec = (strcmp(val, "none") == 0) ? NULL : val;
            break;
        case OPT_NODE:      rc->drive.node_id = (uint8_t)u; break;
        case OPT_MASTER_RATE: rc->master_rate_hz = d; break;
        case OPT_PARAM_STORE:
            if (*val == '\0') {
                snprintf(err, err_len, "--param-store needs a file");
                return SIL_ERR_CONFIG;
            }
            rc->param_store_path = val;
            break;
        case OPT_PIL:       cli->pil_given = true; break;
        case OPT_PIL_ELF:   cli->pil.elf = val; cli->pil_given = true; break;
        case OPT_PIL_TIMEOUT: cli->pil.timeout_s = d; break;
        case OPT_PIL_ICOUNT: cli->pil.icount = true; cli->pil_given = true; break;
        case OPT_RTF:       cli->rtf = d; break;
        case OPT_TIMEOUT:   cli->timeout_s = d; break;
        case OPT_KEEP_STEP: cli->keep_step = true; break;
        }
    }

    /* the PIL target's settings live in cli; rc points at them */
    rc->pil = cli->pil_given ? &cli->pil : NULL;
    return SIL_OK;
}

sil_status_t sil_cli_prepare(const sil_cli_t *cli, sil_scenario_t *sc, char *err,
                             size_t err_len)
{
    const sil_run_config_t *rc = &cli->rc;
    if (sil_run_check(rc, err, err_len) != SIL_OK) {
        return SIL_ERR_CONFIG;
    }
    if (cli->live && (rc->bus_spec == NULL || strcmp(rc->bus_spec, "inproc") == 0)) {
        return fail_usage(err, err_len,
                          "--live needs --bus socketcan:IFACE or --bus socketcand:PORT%s%s", "", "");
    }
    if (rc->pil != NULL && rc->bus_spec == NULL) {
        return fail_usage(err, err_len, "--pil needs a bus (the MCU takes CAN frames); --bus "
                          "none calls the drive's API in this process%s%s", "", "");
    }
    if (cli->live) {
        return SIL_OK;
    }
    char why[4400];
    if (sil_scenario_parse(cli->scenario, sc, why, sizeof(why)) != 0) {
        return fail_usage(err, err_len, "--scenario: %s%s", why, "");
    }
    if (check_scenario(sc, rc, err, err_len) != SIL_OK) {
        sil_scenario_free(sc);
        return SIL_ERR_CONFIG;
    }
    return SIL_OK;
}
