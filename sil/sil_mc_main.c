/*
 * sil_mc_main.c - epac-mc, the seeded Monte Carlo of the closed loop: the
 * same drawn plants (and the same sensor noise) for every requested mode,
 * one sil_mc_run per plant and mode; prints the distribution of the RMS
 * tracking error per mode and the counts of runs whose estimates left their
 * bounds, that faulted or that diverged; optionally one CSV row per run.
 * `epac-mc --help` for use.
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
#include "sil_cli.h"
#include "sil_mc.h"

#define PROG "epac-mc"
#define MAX_MODES 8
#define MAX_RUNS 1000000u


static void usage(FILE *f)
{
    fprintf(f,
        "usage: " PROG " [options]\n"
        "\n"
        "Seeded Monte Carlo of the epac closed loop (firmware application through\n"
        "the SIL port, as epac-sil --bus none): each run draws the plant's m,\n"
        "sigma0, sigma1, sigma2, fc, fs uniformly within +/-SPREAD of the base\n"
        "plant (independently), runs every requested mode on that same plant with\n"
        "the same sensor noise, and checks every tick that the estimates stay in\n"
        "their physical bounds (alpha in [0, 1]; robust: m, sigma0, fc, sigma1,\n"
        "sigma2 estimates > 0 and in their box, |zhat| <= largest z_ss).\n"
        "Run i depends only on (--seed, i): shards (--first) give the same draws.\n"
        "\n"
        "options:\n"
        "  --runs N       number of plants (default 1000)\n"
        "  --first K      index of the first plant (default 0)\n"
        "  --seed N       seed of the draws and the noise (default 1)\n"
        "  --spread X     relative half-width of the draws (default 0.3 = +/-30 %%)\n"
        "  --scenario S   as epac-sil: sine | square | step | file:PATH (default sine)\n"
        "  --duration S   simulated seconds per run (default 10)\n"
        "  --rate HZ      control rate (default 1000)\n"
        "  --mode M       adaptive | viscous | none | robust | pi, repeatable (default:\n"
        "                 adaptive and robust)\n"
        "  --set N=V      firmware parameter (epac-sil --help lists them), for every\n"
        "                 mode, on the firmware's defaults with the paper's idealised\n"
        "                 drive (as epac-sil --paper: force_max 0, v_max 0);\n"
        "                 plant.NAME=V sets the base plant (m, sigma0, sigma1,\n"
        "                 sigma2, fc, fs, vs, kba); repeatable\n"
        "  --res M        encoder resolution, m/count, 0 = ideal (default 1e-6)\n"
        "  --noise X      sensor noise std, m/s (default 1e-3)\n"
        "  --act-force-max N  actuator force limit, N, 0 = none (default 0)\n"
        "  --csv FILE     one row per run and mode: mode, index, the six factors,\n"
        "                 rms and max |v - vd| [m/s] (t >= 1 s), alpha min/max/final,\n"
        "                 final estimates m [kg], sigma0 [N/m], fc [N], sigma1,\n"
        "                 sigma2 [N s/m] (robust; nan otherwise), ticks, ticks out\n"
        "                 of bounds, faults, saturations, diverged (0/1)\n"
        "  --help         this text\n"
        "\n"
        "Percentiles are nearest-rank (p95 = the ceil(0.95 N)-th smallest).\n"
        "exit status: 0 done, 1 run failed, 2 bad options or values\n");
}

static int fail_usage(const char *fmt, const char *a)
{
    fprintf(stderr, PROG ": error: ");
    fprintf(stderr, fmt, a);
    fprintf(stderr, "\n(try " PROG " --help)\n");
    return 2;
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

/* One --set NAME=VALUE; 0 or exit status 2. */
static int apply_set(epac_config_f32_t *fw, sil_mc_config_t *mc, const char *arg)
{
    const char *eq = strchr(arg, '=');
    char name[64];
    if (eq == NULL || eq == arg || (size_t)(eq - arg) >= sizeof(name)) {
        return fail_usage("--set needs NAME=VALUE, got '%s'", arg);
    }
    memcpy(name, arg, (size_t)(eq - arg));
    name[eq - arg] = '\0';
    double v = 0.0;
    if (!sil_cli_parse_double(eq + 1, &v)) {
        return fail_usage("--set: '%s' is not NAME=finite number", arg);
    }
    if (strncmp(name, "plant.", 6) == 0) {
        double *f = plant_field(&mc->base, name + 6);
        if (f == NULL) {
            return fail_usage("unknown plant parameter '%s'", name);
        }
        *f = v;
        return 0;
    }
    const epac_param_id_t id = epac_param_find(name);
    if (id == EPAC_PARAM_NONE || id == EPAC_PARAM_DT || id == EPAC_PARAM_MODE) {
        return fail_usage("unknown parameter '%s' (dt is --rate, mode is --mode)", name);
    }
    if (fabs(v) > 3.4e38 || epac_param_set_f32(fw, id, (float)v) != EPAC_OK) {
        return fail_usage("--set: value rejected in '%s'", arg);
    }
    return 0;
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a;
    const double y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Nearest-rank percentile of sorted x[0..n-1], 0 < p <= 100. */
static double percentile(const double *x, size_t n, double p)
{
    if (n == 0) {
        return (double)NAN;
    }
    size_t k = (size_t)ceil(p / 100.0 * (double)n);
    k = (k < 1u) ? 1u : ((k > n) ? n : k);
    return x[k - 1];
}

/* Median of the runs whose mass factor lies in [lo, hi]. */
static double median_in_mass_bin(const double *rms, const double *fm, size_t n, double lo,
                                 double hi, double *scratch, size_t *count)
{
    size_t k = 0;
    for (size_t i = 0; i < n; i++) {
        if (fm[i] >= lo && fm[i] <= hi) {
            scratch[k++] = rms[i];
        }
    }
    *count = k;
    qsort(scratch, k, sizeof(double), cmp_double);
    return percentile(scratch, k, 50.0);
}

int main(int argc, char **argv)
{
    sil_mc_config_t mc;
    sil_mc_config_default(&mc);
    epac_config_f32_t fw;
    epac_config_default_f32(&fw);
    /* the paper's idealised drive (epac-sil --paper): the robust mode's Monte
     * Carlo is the paper's sine at 10 m/s with no force limit */
    fw.force_max_n = 0.0f;
    fw.v_max_m_per_s = 0.0f;
    uint64_t runs = 1000u;
    uint64_t first = 0u;
    const char *scenario = "sine";
    const char *csv_path = NULL;
    int modes[MAX_MODES];
    int n_modes = 0;

    for (int i = 1; i < argc; i++) {
        const char *key = argv[i];
        if (strcmp(key, "--help") == 0 || strcmp(key, "-h") == 0) {
            usage(stdout);
            return 0;
        }
        if (i + 1 >= argc) {
            return fail_usage("'%s' needs a value or is unknown", key);
        }
        const char *val = argv[++i];
        double d = 0.0;
        uint64_t u = 0u;
        if (strcmp(key, "--runs") == 0) {
            if (!parse_u64(val, &u) || u < 1u || u > MAX_RUNS) {
                return fail_usage("--runs: '%s' is not a count in [1, 1000000]", val);
            }
            runs = u;
        } else if (strcmp(key, "--first") == 0) {
            if (!parse_u64(val, &u)) {
                return fail_usage("--first: '%s' is not a non-negative integer", val);
            }
            first = u;
        } else if (strcmp(key, "--seed") == 0) {
            if (!parse_u64(val, &u)) {
                return fail_usage("--seed: '%s' is not a non-negative integer", val);
            }
            mc.seed = u;
        } else if (strcmp(key, "--spread") == 0) {
            if (!sil_cli_parse_double(val, &d) || d < 0.0 || d > 0.9) {
                return fail_usage("--spread: '%s' is not in [0, 0.9]", val);
            }
            mc.spread = d;
        } else if (strcmp(key, "--scenario") == 0) {
            scenario = val;
        } else if (strcmp(key, "--duration") == 0) {
            if (!sil_cli_parse_double(val, &d) || d <= 0.0 || d > 1.0e5) {
                return fail_usage("--duration: '%s' is not a time in (0, 1e5] s", val);
            }
            mc.duration_s = d;
        } else if (strcmp(key, "--rate") == 0) {
            if (!sil_cli_parse_double(val, &d) || d < 10.0 || d > 1.0e5) {
                return fail_usage("--rate: '%s' is not a rate in [10, 1e5] Hz", val);
            }
            mc.rate_hz = d;
        } else if (strcmp(key, "--mode") == 0) {
            int m = -1;
            for (int k = 0; k < (int)EPAC_MODE_COUNT; k++) {
                if (strcmp(val, sil_mode_names[k]) == 0) {
                    m = k;
                }
            }
            if (m < 0) {
                return fail_usage("--mode: '%s' is not adaptive, viscous, none, robust or pi", val);
            }
            if (n_modes >= MAX_MODES) {
                return fail_usage("--mode: at most 8 modes, '%s' is one too many", val);
            }
            modes[n_modes++] = m;
        } else if (strcmp(key, "--set") == 0) {
            const int st = apply_set(&fw, &mc, val);
            if (st != 0) {
                return st;
            }
        } else if (strcmp(key, "--res") == 0) {
            if (!sil_cli_parse_double(val, &d) || d < 0.0) {
                return fail_usage("--res: '%s' is not a resolution >= 0 m", val);
            }
            mc.sensor_res_m = d;
        } else if (strcmp(key, "--noise") == 0) {
            if (!sil_cli_parse_double(val, &d) || d < 0.0) {
                return fail_usage("--noise: '%s' is not a std >= 0 m/s", val);
            }
            mc.sensor_noise_m_per_s = d;
        } else if (strcmp(key, "--act-force-max") == 0) {
            if (!sil_cli_parse_double(val, &d) || d < 0.0) {
                return fail_usage("--act-force-max: '%s' is not a force >= 0 N", val);
            }
            mc.actuator_force_max_n = d;
        } else if (strcmp(key, "--csv") == 0) {
            csv_path = val;
        } else {
            return fail_usage("unknown option '%s'", key);
        }
    }
    if (n_modes == 0) {
        modes[n_modes++] = EPAC_MODE_ADAPTIVE;
        modes[n_modes++] = EPAC_MODE_ROBUST;
    }
    const char *bad = NULL;
    if (sil_plant_params_validate(&mc.base, &bad) != 0) {
        return fail_usage("invalid base plant parameter '%s'", bad);
    }
    sil_scenario_t sc = {0};
    char err[512];
    if (sil_scenario_parse(scenario, &sc, err, sizeof(err)) != 0) {
        fprintf(stderr, PROG ": error: %s\n", err);
        return 2;
    }
    FILE *csv = NULL;
    if (csv_path != NULL) {
        csv = fopen(csv_path, "w");
        if (csv == NULL) {
            fprintf(stderr, PROG ": error: cannot write %s: %s\n", csv_path, strerror(errno));
            sil_scenario_free(&sc);
            return 1;
        }
        fprintf(csv, "mode,index,m,sigma0,sigma1,sigma2,fc,fs,rms_m_per_s,max_m_per_s,"
                     "alpha_min,alpha_max,alpha_final,m_hat,sigma0_hat,fc_hat,sigma1_hat,sigma2_hat,"
                     "ticks,ticks_out_of_bounds,faults,saturations,diverged\n");
    }
    double *rms = malloc(sizeof(double) * (size_t)runs * (size_t)n_modes);
    double *fm = malloc(sizeof(double) * (size_t)runs);
    double *scratch = malloc(sizeof(double) * (size_t)runs);
    if (rms == NULL || fm == NULL || scratch == NULL) {
        fprintf(stderr, PROG ": error: out of memory for %llu runs\n", (unsigned long long)runs);
        free(rms);
        free(fm);
        free(scratch);
        sil_scenario_free(&sc);
        if (csv != NULL) {
            fclose(csv);
        }
        return 1;
    }
    uint64_t oob_runs[MAX_MODES] = {0};
    uint64_t fault_runs[MAX_MODES] = {0};
    uint64_t div_runs[MAX_MODES] = {0};
    uint64_t sat_runs[MAX_MODES] = {0};
    uint64_t end_out_runs[MAX_MODES] = {0};
    double a_lo[MAX_MODES];
    double a_hi[MAX_MODES];
    for (int k = 0; k < n_modes; k++) {
        a_lo[k] = INFINITY;
        a_hi[k] = -INFINITY;
    }
    int status = 0;
    for (uint64_t i = 0; i < runs && status == 0; i++) {
        const uint64_t index = first + i;
        sil_mc_draw_t draw;
        sil_mc_draw(mc.seed, index, mc.spread, &draw);
        fm[i] = draw.factor[SIL_MC_M];
        for (int k = 0; k < n_modes; k++) {
            epac_config_f32_t cfg = fw;
            cfg.mode = (epac_mode_t)modes[k];
            sil_mc_result_t r;
            if (sil_mc_run(&mc, &cfg, &sc, index, &r, err, sizeof(err)) != 0) {
                fprintf(stderr, PROG ": error: %s\n", err);
                status = 2;
                break;
            }
            rms[(size_t)k * runs + i] = r.diverged ? (double)INFINITY : r.rms_err_m_per_s;
            oob_runs[k] += (r.ticks_out_of_bounds > 0u);
            fault_runs[k] += (r.faults > 0u);
            div_runs[k] += r.diverged;
            sat_runs[k] += (r.saturations > 0u);
            end_out_runs[k] += !(r.alpha_final >= 0.0 && r.alpha_final <= 1.0);
            a_lo[k] = fmin(a_lo[k], r.alpha_min);
            a_hi[k] = fmax(a_hi[k], r.alpha_max);
            if (csv != NULL) {
                fprintf(csv, "%s,%llu", sil_mode_names[modes[k]], (unsigned long long)index);
                for (int j = 0; j < SIL_MC_NPARAM; j++) {
                    fprintf(csv, ",%.6f", draw.factor[j]);
                }
                fprintf(csv, ",%.9g,%.9g,%.6g,%.6g,%.6g", r.rms_err_m_per_s, r.max_err_m_per_s,
                        r.alpha_min, r.alpha_max, r.alpha_final);
                for (int j = 0; j < EPAC_ROB_NPAR; j++) {
                    fprintf(csv, ",%.6g", r.theta_final[j]);
                }
                fprintf(csv, ",%llu,%llu,%u,%u,%d\n", (unsigned long long)r.ticks,
                        (unsigned long long)r.ticks_out_of_bounds, r.faults, r.saturations,
                        r.diverged ? 1 : 0);
            }
        }
    }
    if (csv != NULL && fclose(csv) != 0 && status == 0) {
        fprintf(stderr, PROG ": error: cannot write %s\n", csv_path);
        status = 1;
    }
    if (status == 0) {
        printf(PROG ": %s, %llu plants (seed %llu, first %llu), +/-%.0f %% on m sigma0 sigma1 "
               "sigma2 fc fs, sensor res %g m noise %g m/s, %g s at %g Hz, RMS over t >= %g s\n",
               scenario, (unsigned long long)runs, (unsigned long long)mc.seed,
               (unsigned long long)first, 100.0 * mc.spread, mc.sensor_res_m,
               mc.sensor_noise_m_per_s, mc.duration_s, mc.rate_hz, mc.metrics.t_start_s);
        printf("%-9s %6s %9s %9s %9s %8s %7s %6s %8s %7s %19s %9s %9s\n", "mode", "runs",
               "rms med", "rms p95", "rms max", "out-of-b", "end-out", "faults", "diverged",
               "clipped", "alpha [min, max]", "med m~1", "med m<0.8");
        for (int k = 0; k < n_modes; k++) {
            double *x = &rms[(size_t)k * runs];
            size_t c1 = 0;
            size_t c2 = 0;
            const double near = median_in_mass_bin(x, fm, (size_t)runs, 0.9, 1.1, scratch, &c1);
            const double light = median_in_mass_bin(x, fm, (size_t)runs, 0.0, 0.8, scratch, &c2);
            memcpy(scratch, x, sizeof(double) * (size_t)runs);
            qsort(scratch, (size_t)runs, sizeof(double), cmp_double);
            printf("%-9s %6llu %9.5f %9.5f %9.5f %8llu %7llu %6llu %8llu %7llu   [%7.4f, %7.4f] "
                   "%9.5f %9.5f\n",
                   sil_mode_names[modes[k]], (unsigned long long)runs,
                   percentile(scratch, (size_t)runs, 50.0), percentile(scratch, (size_t)runs, 95.0),
                   scratch[runs - 1], (unsigned long long)oob_runs[k],
                   (unsigned long long)end_out_runs[k],
                   (unsigned long long)fault_runs[k], (unsigned long long)div_runs[k],
                   (unsigned long long)sat_runs[k], a_lo[k], a_hi[k], near, light);
        }
        printf("out-of-b: runs with an estimate outside its physical bounds at some tick "
               "(alpha outside [0, 1]; robust also\n  a parameter outside its box or "
               "|zhat| > z_ss max); end-out: runs whose final alpha is outside [0, 1];\n"
               "  clipped: runs where the force limit clipped; med m~1, med m<0.8: median "
               "rms of the runs with the plant's\n  mass factor in [0.9, 1.1] and in "
               "[0.7, 0.8]\n");
    }
    free(rms);
    free(fm);
    free(scratch);
    sil_scenario_free(&sc);
    return status;
}
