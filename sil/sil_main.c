/*
 * sil_main.c - epac-sil, the batch SIL harness: the firmware compensator
 * against the C plant on a scenario; writes DIR/trace.csv and
 * DIR/summary.json and prints a short summary.  `epac-sil --help` for use.
 *
 * Exit status: 0 done, 1 the run failed (I/O), 2 bad options or values.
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
#include "sil_live.h"
#include "sil_plant.h"
#include "sil_run.h"

#define PROG "epac-sil"

static const char *mode_names[EPAC_MODE_COUNT] = {"adaptive", "viscous", "none", "robust"};

/* SIL-side names accepted by --set, besides the firmware's parameter table. */
typedef struct {
    const char *name;
    const char *unit;
    const char *doc;
} sil_name_t;

static const sil_name_t plant_names[] = {
    {"plant.m", "kg", "plant mass"},
    {"plant.sigma0", "N/m", "plant bristle stiffness"},
    {"plant.sigma1", "N*s/m", "plant bristle damping"},
    {"plant.sigma2", "N*s/m", "plant viscous coefficient"},
    {"plant.fc", "N", "plant Coulomb level f_m"},
    {"plant.fs", "N", "plant static level f_M"},
    {"plant.vs", "m/s", "plant Stribeck velocity"},
    {"plant.kba", "-", "plant z_ba/z_ss"},
    {"sensor.res", "m/count", "encoder resolution, 0 = ideal velocity"},
    {"sensor.noise", "m/s", "std of Gaussian velocity noise, 0 = off"},
    {"act.force_max", "N", "actuator force limit, 0 = none"},
    {"act.tau", "s", "actuator first-order lag, 0 = none"},
    {"metrics.t_start", "s", "metrics window start"},
    {"metrics.edge_window", "s", "time left out after each square edge"},
    {"watchdog_ms", "ms", "drive: SetVelocity watchdog, 0 = off (default 100)"},
    {"telemetry_hz", "Hz", "drive: telemetry rate, 0 = off ... control rate (default 100)"},
    {"heartbeat_ms", "ms", "drive: heartbeat period (default 100)"},
};

static void usage(FILE *f)
{
    fprintf(f,
        "usage: " PROG " [options]\n"
        "\n"
        "Runs the epac firmware compensator (float32) against the C plant model of\n"
        "the single-state elastoplastic friction (double, RK4) and writes\n"
        "DIR/trace.csv (t,vd,vd_dot,v,u,z,zhat,vhat,alpha,ahat; SI units: s, m/s,\n"
        "m/s^2, N, m; v, z, alpha are the plant's truth) and DIR/summary.json.\n"
        "\n"
        "options:\n"
        "  --scenario S   sine | square | step | file:PATH  (default sine)\n"
        "                 sine[:AMP:OMEGA]  AMP sin(OMEGA t), default 10 m/s, 10 rad/s\n"
        "                 square[:AMP:PERIOD]  +/-AMP, default 10 m/s, 2 s\n"
        "                 step[:AMP:T0]  0 then AMP from T0, default 1 m/s, 0.5 s\n"
        "                 file:PATH  CSV with header, columns t,vd[,vd_dot]\n"
        "  --duration S   simulated seconds (default 10)\n"
        "  --rate HZ      control rate (default 1000)\n"
        "  --substeps N   RK4 substeps per control period (default 10)\n"
        "  --mode M       adaptive | viscous | none | robust (default adaptive)\n"
        "  --set N=V      set a parameter (repeatable; names below)\n"
        "  --seed N       seed of the sensor noise (default 1)\n"
        "  --decimate N   write every Nth tick to trace.csv (default 1)\n"
        "  --out DIR      output folder, created if missing (default epac-sil-out)\n"
        "  --bus SPEC     the drive bus: inproc (default) | socketcan:IFACE |\n"
        "                 socketcand:PORT | none (no protocol: the harness calls\n"
        "                 the control application directly); every frame goes to\n"
        "                 DIR/bus.log (candump -L)\n"
        "  --node N       drive node id, 1..62 (default 1)\n"
        "  --master-rate HZ  SetVelocity rate of the in-process master (default:\n"
        "                 the control rate)\n"
        "  --live         live mode: no scenario and no in-process master; the\n"
        "                 drive and plant run paced to wall time on --bus\n"
        "                 (socketcan:IFACE or socketcand:PORT, PORT 0 = any free)\n"
        "                 waiting for an outside master, until SIGINT/SIGTERM or\n"
        "                 --timeout; prints 'epac-sil: live on BUS node N [port P]'\n"
        "                 once the bus is up\n"
        "  --rtf X        live: real-time factor, simulated s per wall s (default 1)\n"
        "  --timeout S    live: stop after S wall seconds (default 0 = never)\n"
        "  --help         this text\n"
        "\n"
        "parameters (--set NAME=VALUE): a bare model name (m, sigma0, sigma1,\n"
        "sigma2, fc, fs, vs, kba) sets the firmware's model AND the plant's (a\n"
        "matched model); plant.NAME sets the plant only (model mismatch).\n");
    for (int i = 1; i < (int)EPAC_PARAM_COUNT; i++) {
        const epac_param_info_t *p = epac_param_info((epac_param_id_t)i);
        fprintf(f, "  %-20s [%s] %s\n", p->name, p->unit, p->doc);
    }
    for (size_t i = 0; i < sizeof(plant_names) / sizeof(plant_names[0]); i++) {
        fprintf(f, "  %-20s [%s] %s\n", plant_names[i].name, plant_names[i].unit,
                plant_names[i].doc);
    }
    fprintf(f, "\nexit status: 0 done, 1 run failed, 2 bad options or values\n");
}

static int fail_usage(const char *fmt, const char *a, const char *b)
{
    fprintf(stderr, PROG ": error: ");
    fprintf(stderr, fmt, a, b);
    fprintf(stderr, "\n(try " PROG " --help)\n");
    return 2;
}

/* Strict number parsing: the whole string, finite. */
static bool parse_double(const char *s, double *out)
{
    if (s == NULL || *s == '\0') {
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

static bool parse_u64(const char *s, uint64_t *out)
{
    if (s == NULL || *s == '\0' || *s == '-' || *s == '+') {
        return false;
    }
    char *end = NULL;
    errno = 0;
    const unsigned long long v = strtoull(s, &end, 10);
    if (errno != 0 || *end != '\0') {
        return false;
    }
    *out = (uint64_t)v;
    return true;
}

/* Plant field behind a model name ("m", "sigma0", ...), or NULL. */
static double *plant_field(sil_plant_params_t *p, const char *name)
{
    if (strcmp(name, "m") == 0) return &p->mass_kg;
    if (strcmp(name, "sigma0") == 0) return &p->sigma0_n_per_m;
    if (strcmp(name, "sigma1") == 0) return &p->sigma1_ns_per_m;
    if (strcmp(name, "sigma2") == 0) return &p->sigma2_ns_per_m;
    if (strcmp(name, "fc") == 0) return &p->fc_n;
    if (strcmp(name, "fs") == 0) return &p->fs_n;
    if (strcmp(name, "vs") == 0) return &p->vs_m_per_s;
    if (strcmp(name, "kba") == 0) return &p->k_ba;
    return NULL;
}

/* Apply one NAME=VALUE; returns 0 or an exit status (2). */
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
    if (strncmp(name, "plant.", 6) == 0) {
        double *f = plant_field(&rc->world.plant, name + 6);
        if (f == NULL) {
            return fail_usage("unknown parameter '%s'%s", name, "");
        }
        *f = v;
        return 0;
    }
    if (strcmp(name, "sensor.res") == 0) { rc->world.sensor.resolution_m = v; return 0; }
    if (strcmp(name, "sensor.noise") == 0) { rc->world.sensor.noise_std_m_per_s = v; return 0; }
    if (strcmp(name, "act.force_max") == 0) { rc->world.actuator.force_max_n = v; return 0; }
    if (strcmp(name, "act.tau") == 0) { rc->world.actuator.tau_s = v; return 0; }
    if (strcmp(name, "metrics.t_start") == 0) { rc->metrics.t_start_s = v; return 0; }
    if (strcmp(name, "metrics.edge_window") == 0) { rc->metrics.exclude_after_edge_s = v; return 0; }
    if (strcmp(name, "watchdog_ms") == 0 || strcmp(name, "heartbeat_ms") == 0) {
        if (v < 0.0 || v > 60000.0 || v != floor(v)) {
            return fail_usage("--set %s: '%s' is not a whole number of ms in [0, 60000]",
                              name, eq + 1);
        }
        if (name[0] == 'w') {
            rc->drive.watchdog_ms = (uint32_t)v;
        } else {
            rc->drive.heartbeat_ms = (uint32_t)v;
        }
        return 0;
    }
    if (strcmp(name, "telemetry_hz") == 0) { rc->drive.telemetry_hz = (float)v; return 0; }

    const epac_param_id_t id = epac_param_find(name);
    if (id == EPAC_PARAM_NONE) {
        return fail_usage("unknown parameter '%s'%s", name, "");
    }
    if ((double)(float)v != v && fabs(v) > (double)3.4e38f) {
        return fail_usage("--set %s: '%s' does not fit a float", name, eq + 1);
    }
    const epac_status_t st = epac_param_set_f32(&rc->fw, id, (float)v);
    if (st != EPAC_OK) {
        return fail_usage("--set %s: value rejected (%s)", name, epac_status_str(st));
    }
    if (id == EPAC_PARAM_DT && v > 0.0) {
        rc->rate_hz = 1.0 / v;    /* dt and --rate are one setting */
    }
    double *pf = plant_field(&rc->world.plant, name);
    if (pf != NULL) {
        *pf = v;    /* a bare model name keeps firmware and plant matched */
    }
    return 0;
}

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

/* JSON number, or null for NaN/Inf. */
static void json_num(FILE *f, const char *key, double v, bool last)
{
    if (isfinite(v)) {
        fprintf(f, "    \"%s\": %.9g%s\n", key, v, last ? "" : ",");
    } else {
        fprintf(f, "    \"%s\": null%s\n", key, last ? "" : ",");
    }
}

static int write_summary(const char *path, const char *scenario, const sil_run_config_t *rc,
                         uint64_t seed, const sil_run_result_t *r, const sil_live_result_t *live)
{
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        return -1;
    }
    const sil_metrics_result_t *m = &r->metrics;
    fprintf(f, "{\n");
    fprintf(f, "  \"scenario\": \"");
    for (const char *c = scenario; *c != '\0'; c++) {   /* JSON string escape */
        if (*c == '"' || *c == '\\') {
            fputc('\\', f);
        }
        if ((unsigned char)*c < 0x20u) {
            fprintf(f, "\\u%04x", (unsigned)(unsigned char)*c);
        } else {
            fputc(*c, f);
        }
    }
    fprintf(f, "\",\n");
    fprintf(f, "  \"mode\": \"%s\",\n", mode_names[rc->fw.mode]);
    fprintf(f, "  \"duration_s\": %.9g,\n", rc->duration_s);
    fprintf(f, "  \"rate_hz\": %.9g,\n", rc->rate_hz);
    fprintf(f, "  \"substeps\": %u,\n", rc->world.substeps);
    fprintf(f, "  \"seed\": %llu,\n", (unsigned long long)seed);
    fprintf(f, "  \"ticks\": %llu,\n", (unsigned long long)r->ticks);
    fprintf(f, "  \"metrics\": {\n");
    json_num(f, "t_start_s", rc->metrics.t_start_s, false);
    json_num(f, "edge_window_s", rc->metrics.exclude_after_edge_s, false);
    json_num(f, "rms_err_m_per_s", m->rms_err_m_per_s, false);
    json_num(f, "max_err_m_per_s", m->max_abs_err_m_per_s, false);
    json_num(f, "rms_z_err_m", m->rms_zerr_m, false);
    json_num(f, "alpha_hat_min", m->alpha_min, false);
    json_num(f, "alpha_hat_max", m->alpha_max, false);
    json_num(f, "alpha_hat_final", m->alpha_final, false);
    json_num(f, "max_abs_u_n", m->max_abs_u_n, false);
    fprintf(f, "    \"window_samples\": %llu\n", (unsigned long long)m->n_window);
    fprintf(f, "  },\n");
    fprintf(f, "  \"counters\": {\n");
    fprintf(f, "    \"sensor_faults\": %u,\n", r->app.sensor_faults);
    fprintf(f, "    \"actuator_faults\": %u,\n", r->app.actuator_faults);
    fprintf(f, "    \"compensator_faults\": %u,\n", r->app.comp_faults);
    fprintf(f, "    \"input_rejects\": %u,\n", r->comp.input_rejects);
    fprintf(f, "    \"saturations\": %u,\n", r->comp.saturations);
    fprintf(f, "    \"diverged\": %u,\n", r->comp.diverged);
    fprintf(f, "    \"adapt_frozen\": %u\n", r->adapt_frozen);
    fprintf(f, "  },\n");
    if (live != NULL) {
        fprintf(f, "  \"live\": {\n");
        fprintf(f, "    \"wall_s\": %.6f,\n", live->wall_s);
        fprintf(f, "    \"overruns\": %llu,\n", (unsigned long long)live->overruns);
        fprintf(f, "    \"late_max_s\": %.6f,\n", live->late_max_s);
        fprintf(f, "    \"port\": %u\n", live->port);
        fprintf(f, "  },\n");
    }
    if (rc->bus_spec != NULL) {
        const epac_drive_counters_t *dc = &r->drive;
        fprintf(f, "  \"bus\": {\n");
        fprintf(f, "    \"spec\": \"%s\",\n", rc->bus_spec);
        fprintf(f, "    \"node\": %u,\n", (unsigned)rc->drive.node_id);
        fprintf(f, "    \"final_state\": \"%s\",\n", epac_drive_state_str(r->final_state));
        fprintf(f, "    \"final_fault\": \"%s\",\n", epac_drive_fault_str(r->final_fault));
        fprintf(f, "    \"frames_on_bus\": %llu,\n",
                (unsigned long long)(r->bus.tx_frames + r->bus.rx_frames));
        fprintf(f, "    \"socket_drops\": %llu,\n", (unsigned long long)r->bus.socket_drops);
        fprintf(f, "    \"queue_drops\": %llu,\n", (unsigned long long)r->bus.rx_queue_drops);
        fprintf(f, "    \"master_sent\": %llu,\n", (unsigned long long)r->master_sent);
        fprintf(f, "    \"master_received\": %llu,\n", (unsigned long long)r->master_received);
        fprintf(f, "    \"drive_rx_accepted\": %u,\n", dc->rx_accepted);
        fprintf(f, "    \"drive_rx_rejected\": %u,\n", dc->rx_rejected);
        fprintf(f, "    \"drive_rx_ignored\": %u,\n", dc->rx_ignored);
        fprintf(f, "    \"drive_tx_frames\": %u,\n", dc->tx_frames);
        fprintf(f, "    \"drive_tx_overflow\": %u,\n", dc->tx_overflow);
        fprintf(f, "    \"telemetry_samples\": %u,\n", dc->telemetry_samples);
        fprintf(f, "    \"watchdog_trips\": %u\n", dc->watchdog_trips);
        fprintf(f, "  },\n");
    }
    fprintf(f, "  \"params\": {\n");
    for (int i = 1; i < (int)EPAC_PARAM_COUNT; i++) {
        float v = 0.0f;
        (void)epac_param_get_f32(&rc->fw, (epac_param_id_t)i, &v);
        fprintf(f, "    \"%s\": %.9g,\n", epac_param_info((epac_param_id_t)i)->name, (double)v);
    }
    const sil_plant_params_t *pp = &rc->world.plant;
    fprintf(f, "    \"plant.m\": %.9g,\n    \"plant.sigma0\": %.9g,\n"
               "    \"plant.sigma1\": %.9g,\n    \"plant.sigma2\": %.9g,\n"
               "    \"plant.fc\": %.9g,\n    \"plant.fs\": %.9g,\n"
               "    \"plant.vs\": %.9g,\n    \"plant.kba\": %.9g,\n",
            pp->mass_kg, pp->sigma0_n_per_m, pp->sigma1_ns_per_m, pp->sigma2_ns_per_m,
            pp->fc_n, pp->fs_n, pp->vs_m_per_s, pp->k_ba);
    fprintf(f, "    \"sensor.res\": %.9g,\n    \"sensor.noise\": %.9g,\n"
               "    \"act.force_max\": %.9g,\n    \"act.tau\": %.9g\n",
            rc->world.sensor.resolution_m, rc->world.sensor.noise_std_m_per_s,
            rc->world.actuator.force_max_n, rc->world.actuator.tau_s);
    fprintf(f, "  }\n}\n");
    return (fclose(f) == 0) ? 0 : -1;
}

int main(int argc, char **argv)
{
    sil_run_config_t rc;
    sil_run_config_default(&rc);
    const char *scenario = "sine";
    const char *out_dir = "epac-sil-out";
    uint64_t seed = 1u;
    rc.world.sensor.seed = seed;
    bool live = false;
    double rtf = 1.0;
    double timeout_s = 0.0;

    for (int i = 1; i < argc; i++) {
        const char *opt = argv[i];
        if (strcmp(opt, "--help") == 0 || strcmp(opt, "-h") == 0) {
            usage(stdout);
            return 0;
        }
        if (strcmp(opt, "--live") == 0) {
            live = true;
            continue;
        }
        if (strncmp(opt, "--", 2) != 0) {
            return fail_usage("unexpected argument '%s'%s", opt, "");
        }
        /* every other option takes a value: --opt VALUE or --opt=VALUE */
        char key[32];
        const char *val = NULL;
        const char *eq = strchr(opt, '=');
        if (eq != NULL) {
            const size_t len = (size_t)(eq - opt);
            if (len >= sizeof(key)) {
                return fail_usage("unknown option '%s'%s", opt, "");
            }
            memcpy(key, opt, len);
            key[len] = '\0';
            val = eq + 1;
        } else {
            if (strlen(opt) >= sizeof(key)) {
                return fail_usage("unknown option '%s'%s", opt, "");
            }
            strcpy(key, opt);
            if (i + 1 >= argc) {
                return fail_usage("option %s needs a value%s", opt, "");
            }
            val = argv[++i];
        }
        double d = 0.0;
        uint64_t u = 0u;
        if (strcmp(key, "--scenario") == 0) {
            scenario = val;
        } else if (strcmp(key, "--duration") == 0) {
            if (!parse_double(val, &d) || !(d > 0.0) || d > 1.0e6) {
                return fail_usage("--duration: '%s' is not a time in (0, 1e6] s%s", val, "");
            }
            rc.duration_s = d;
        } else if (strcmp(key, "--rate") == 0) {
            if (!parse_double(val, &d) || !(d >= 1.0) || d > 1.0e6) {
                return fail_usage("--rate: '%s' is not a rate in [1, 1e6] Hz%s", val, "");
            }
            rc.rate_hz = d;
            rc.fw.dt_s = (float)(1.0 / d);
        } else if (strcmp(key, "--substeps") == 0) {
            if (!parse_u64(val, &u) || u < 1u || u > 100000u) {
                return fail_usage("--substeps: '%s' is not a count in [1, 100000]%s", val, "");
            }
            rc.world.substeps = (unsigned)u;
        } else if (strcmp(key, "--mode") == 0) {
            int m = -1;
            for (int k = 0; k < (int)EPAC_MODE_COUNT; k++) {
                if (strcmp(val, mode_names[k]) == 0) {
                    m = k;
                }
            }
            if (m < 0) {
                return fail_usage("--mode: '%s' is not adaptive, viscous, none or robust%s", val, "");
            }
            rc.fw.mode = (epac_mode_t)m;
        } else if (strcmp(key, "--set") == 0) {
            const int st = apply_set(&rc, val);
            if (st != 0) {
                return st;
            }
        } else if (strcmp(key, "--seed") == 0) {
            if (!parse_u64(val, &u)) {
                return fail_usage("--seed: '%s' is not a non-negative integer%s", val, "");
            }
            seed = u;
            rc.world.sensor.seed = seed;
        } else if (strcmp(key, "--decimate") == 0) {
            if (!parse_u64(val, &u) || u < 1u || u > 1000000u) {
                return fail_usage("--decimate: '%s' is not a count in [1, 1e6]%s", val, "");
            }
            rc.decimate = (unsigned)u;
        } else if (strcmp(key, "--bus") == 0) {
            rc.bus_spec = (strcmp(val, "none") == 0) ? NULL : val;
        } else if (strcmp(key, "--node") == 0) {
            if (!parse_u64(val, &u) || u < 1u || u > 62u) {
                return fail_usage("--node: '%s' is not a node id in [1, 62]%s", val, "");
            }
            rc.drive.node_id = (uint8_t)u;
        } else if (strcmp(key, "--master-rate") == 0) {
            if (!parse_double(val, &d) || !(d > 0.0) || d > 1.0e6) {
                return fail_usage("--master-rate: '%s' is not a rate in (0, 1e6] Hz%s", val, "");
            }
            rc.master_rate_hz = d;
        } else if (strcmp(key, "--rtf") == 0) {
            if (!parse_double(val, &d) || !(d > 0.0) || d > 1.0e4) {
                return fail_usage("--rtf: '%s' is not a factor in (0, 1e4]%s", val, "");
            }
            rtf = d;
        } else if (strcmp(key, "--timeout") == 0) {
            if (!parse_double(val, &d) || d < 0.0 || d > 1.0e7) {
                return fail_usage("--timeout: '%s' is not a time in [0, 1e7] s%s", val, "");
            }
            timeout_s = d;
        } else if (strcmp(key, "--out") == 0) {
            if (*val == '\0') {
                return fail_usage("--out needs a folder%s%s", "", "");
            }
            out_dir = val;
        } else {
            return fail_usage("unknown option '%s'%s", key, "");
        }
    }

    epac_param_id_t bad = EPAC_PARAM_NONE;
    const epac_status_t vst = epac_config_validate_f32(&rc.fw, &bad);
    if (vst != EPAC_OK) {
        const epac_param_info_t *info = epac_param_info(bad);
        return fail_usage("invalid firmware parameter '%s': %s",
                          info ? info->name : "?", epac_status_str(vst));
    }
    const char *bad_field = NULL;
    if (sil_world_config_validate(&rc.world, &bad_field) != 0) {
        return fail_usage("invalid plant/sensor/actuator parameter '%s'%s",
                          bad_field ? bad_field : "?", "");
    }
    if (live && (rc.bus_spec == NULL || strcmp(rc.bus_spec, "inproc") == 0)) {
        return fail_usage("--live needs --bus socketcan:IFACE or --bus socketcand:PORT%s%s", "", "");
    }
    sil_scenario_t sc = {0};
    char err[512];
    if (live) {
        scenario = "live";
    } else if (sil_scenario_parse(scenario, &sc, err, sizeof(err)) != 0) {
        return fail_usage("--scenario: %s%s", err, "");
    }
    if (make_dirs(out_dir) != 0) {
        fprintf(stderr, PROG ": error: cannot create %s: %s\n", out_dir, strerror(errno));
        sil_scenario_free(&sc);
        return 1;
    }
    char path[4200];
    char log_path[4200];
    snprintf(log_path, sizeof(log_path), "%s/bus.log", out_dir);
    rc.bus_log_path = (rc.bus_spec != NULL) ? log_path : NULL;
    snprintf(path, sizeof(path), "%s/trace.csv", out_dir);
    FILE *trace = fopen(path, "w");
    if (trace == NULL) {
        fprintf(stderr, PROG ": error: cannot write %s: %s\n", path, strerror(errno));
        sil_scenario_free(&sc);
        return 1;
    }
    static char trace_buf[1 << 16];
    setvbuf(trace, trace_buf, _IOFBF, sizeof(trace_buf));
    sil_run_result_t res;
    sil_live_result_t live_res;
    int st = 0;
    if (live) {
        const sil_live_config_t lc = {.run = rc, .rtf = rtf, .timeout_s = timeout_s};
        st = sil_live(&lc, stdout, trace, &live_res, err, sizeof(err));
        res = live_res.run;
    } else {
        st = sil_run(&rc, &sc, trace, &res, err, sizeof(err));
    }
    if (fclose(trace) != 0 && st == 0) {
        snprintf(err, sizeof(err), "cannot write the trace: %s", strerror(errno));
        st = -1;
    }
    sil_scenario_free(&sc);
    if (st != 0) {
        fprintf(stderr, PROG ": error: %s\n", err);
        return (strncmp(err, "invalid", 7) == 0) ? 2 : 1;
    }
    snprintf(path, sizeof(path), "%s/summary.json", out_dir);
    if (write_summary(path, scenario, &rc, seed, &res, live ? &live_res : NULL) != 0) {
        fprintf(stderr, PROG ": error: cannot write %s\n", path);
        return 1;
    }
    const sil_metrics_result_t *m = &res.metrics;
    printf("%s: %s, mode %s, %.6g s at %.6g Hz, %u substeps, %llu ticks\n", PROG, scenario,
           mode_names[rc.fw.mode], (double)res.ticks / rc.rate_hz, rc.rate_hz,
           rc.world.substeps, (unsigned long long)res.ticks);
    printf("  RMS |v - vd|   %.6f m/s   (t >= %g s, %llu samples)\n", m->rms_err_m_per_s,
           rc.metrics.t_start_s, (unsigned long long)m->n_window);
    printf("  max |v - vd|   %.6f m/s\n", m->max_abs_err_m_per_s);
    printf("  RMS (z - zhat) %.6f m\n", m->rms_zerr_m);
    printf("  alpha_hat      min %.4f  max %.4f  final %.4f\n", m->alpha_min,
           m->alpha_max, m->alpha_final);
    printf("  max |u|        %.2f N\n", m->max_abs_u_n);
    printf("  faults         sensor %u  compensator %u  saturations %u  adapt frozen %u\n",
           res.app.sensor_faults, res.app.comp_faults, res.comp.saturations,
           res.adapt_frozen);
    if (live) {
        printf("  live           %.1f s wall, %llu overruns, latest tick %.3f ms late, "
               "socket drops %llu\n", live_res.wall_s, (unsigned long long)live_res.overruns,
               1e3 * live_res.late_max_s, (unsigned long long)res.bus.socket_drops);
    }
    if (rc.bus_spec != NULL) {
        printf("  bus %-9s  %llu frames (master sent %llu, drive sent %u), drive %s, "
               "rejected %u, tx overflow %u\n", rc.bus_spec,
               (unsigned long long)(res.bus.tx_frames + res.bus.rx_frames),
               (unsigned long long)res.master_sent, res.drive.tx_frames,
               epac_drive_state_str(res.final_state), res.drive.rx_rejected,
               res.drive.tx_overflow);
    }
    printf("  wrote %s/trace.csv (%llu rows), %s%s/summary.json\n", out_dir,
           (unsigned long long)res.trace_rows, (rc.bus_spec != NULL) ? "bus.log, " : "",
           out_dir);
    return 0;
}
