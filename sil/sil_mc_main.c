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
        "Seeded Monte Carlo of the epac closed loop (the drive in a SIL session,\n"
        "as epac-sil --bus none --paper): each run draws the plant's m,\n"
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

/* ---- the command line ----------------------------------------------------------- */

/* What epac-mc's options say. */
typedef struct {
    sil_mc_config_t mc;        /* the Monte Carlo's settings (sil_mc.h) */
    epac_config_f32_t fw;      /* firmware parameters every mode starts from */
    uint64_t runs;             /* --runs, plants, count */
    uint64_t first;            /* --first, index of the first plant */
    const char *scenario;      /* --scenario spec (points into argv) */
    const char *csv_path;      /* --csv, NULL = no CSV */
    int modes[MAX_MODES];      /* --mode, epac_mode_t values in the order given */
    int n_modes;               /* how many modes[] holds */
} mc_cli_t;

/* A value outside its option's rule: "OPTION: 'VALUE' is not RULE"; exit status 2. */
static int fail_value(const char *option, const char *val, const char *rule)
{
    fprintf(stderr, PROG ": error: %s: '%s' is not %s\n(try " PROG " --help)\n", option, val,
            rule);
    return 2;
}

/* The defaults: sil_mc_config_default, the firmware's defaults with the
 * paper's idealised drive (epac-sil --paper: the robust mode's Monte Carlo
 * is the paper's sine at 10 m/s with no force limit), 1000 plants from 0. */
static void cli_default(mc_cli_t *cli)
{
    sil_mc_config_default(&cli->mc);
    epac_config_default_f32(&cli->fw);
    cli->fw.force_max_n = 0.0f;
    cli->fw.v_max_m_per_s = 0.0f;
    cli->runs = 1000u;
    cli->first = 0u;
    cli->scenario = "sine";
    cli->csv_path = NULL;
    cli->n_modes = 0;
}

/* --runs, --first, --seed: a whole number in [min, max].  0 when key is one
 * of them and its value is good, 2 (printed) when not, -1 for another key. */
static int parse_count_option(mc_cli_t *cli, const char *key, const char *val)
{
    const struct {
        const char *name;
        uint64_t *value;
        uint64_t min, max;
        const char *rule;
    } counts[] = {
        {"--runs", &cli->runs, 1u, MAX_RUNS, "a count in [1, 1000000]"},
        {"--first", &cli->first, 0u, UINT64_MAX, "a non-negative integer"},
        {"--seed", &cli->mc.seed, 0u, UINT64_MAX, "a non-negative integer"},
    };
    for (size_t k = 0; k < sizeof(counts) / sizeof(counts[0]); k++) {
        if (strcmp(key, counts[k].name) == 0) {
            uint64_t u = 0u;
            if (!parse_u64(val, &u) || u < counts[k].min || u > counts[k].max) {
                return fail_value(key, val, counts[k].rule);
            }
            *counts[k].value = u;
            return 0;
        }
    }
    return -1;
}

/* The real-valued options: a finite number in [min, max] ((min, max] when
 * min_open).  0 when key is one of them and its value is good, 2 (printed)
 * when not, -1 for another key. */
static int parse_real_option(sil_mc_config_t *mc, const char *key, const char *val)
{
    const struct {
        const char *name;
        double *value;
        double min, max;
        bool min_open;
        const char *rule;
    } reals[] = {
        {"--spread", &mc->spread, 0.0, 0.9, false, "in [0, 0.9]"},
        {"--duration", &mc->duration_s, 0.0, 1.0e5, true, "a time in (0, 1e5] s"},
        {"--rate", &mc->rate_hz, 10.0, 1.0e5, false, "a rate in [10, 1e5] Hz"},
        {"--res", &mc->sensor_res_m, 0.0, HUGE_VAL, false, "a resolution >= 0 m"},
        {"--noise", &mc->sensor_noise_m_per_s, 0.0, HUGE_VAL, false, "a std >= 0 m/s"},
        {"--act-force-max", &mc->actuator_force_max_n, 0.0, HUGE_VAL, false, "a force >= 0 N"},
    };
    for (size_t k = 0; k < sizeof(reals) / sizeof(reals[0]); k++) {
        if (strcmp(key, reals[k].name) == 0) {
            double d = 0.0;
            if (!sil_cli_parse_double(val, &d) || d < reals[k].min ||
                (reals[k].min_open && d <= reals[k].min) || d > reals[k].max) {
                return fail_value(key, val, reals[k].rule);
            }
            *reals[k].value = d;
            return 0;
        }
    }
    return -1;
}

/* --mode M: one more mode to run; 0, or exit status 2. */
static int add_mode(mc_cli_t *cli, const char *val)
{
    int m = -1;
    /* the velocity modes: the force mode has no velocity to track */
    for (int k = 0; k < (int)EPAC_MODE_FORCE; k++) {
        if (strcmp(val, sil_mode_names[k]) == 0) {
            m = k;
        }
    }
    if (m < 0) {
        return fail_usage("--mode: '%s' is not adaptive, viscous, none, robust or pi", val);
    }
    if (cli->n_modes >= MAX_MODES) {
        return fail_usage("--mode: at most 8 modes, '%s' is one too many", val);
    }
    cli->modes[cli->n_modes++] = m;
    return 0;
}

/* One option with its value; 0, or exit status 2. */
static int parse_option(mc_cli_t *cli, const char *key, const char *val)
{
    int st = parse_count_option(cli, key, val);
    if (st < 0) {
        st = parse_real_option(&cli->mc, key, val);
    }
    if (st >= 0) {
        return st;
    }
    if (strcmp(key, "--scenario") == 0) {
        cli->scenario = val;
        return 0;
    }
    if (strcmp(key, "--csv") == 0) {
        cli->csv_path = val;
        return 0;
    }
    if (strcmp(key, "--mode") == 0) {
        return add_mode(cli, val);
    }
    if (strcmp(key, "--set") == 0) {
        return apply_set(&cli->fw, &cli->mc, val);
    }
    return fail_usage("unknown option '%s'", key);
}

/* argv into cli, the options in order (the first bad one ends it), then the
 * default modes (adaptive and robust) and the base plant's check.  Exit
 * status: 0 to run, 2 on a bad option; *help set (status 0) when --help
 * printed the usage. */
static int parse_args(mc_cli_t *cli, int argc, char **argv, bool *help)
{
    cli_default(cli);
    *help = false;
    for (int i = 1; i < argc; i++) {
        const char *key = argv[i];
        if (strcmp(key, "--help") == 0 || strcmp(key, "-h") == 0) {
            usage(stdout);
            *help = true;
            return 0;
        }
        if (i + 1 >= argc) {
            return fail_usage("'%s' needs a value or is unknown", key);
        }
        const int st = parse_option(cli, key, argv[++i]);
        if (st != 0) {
            return st;
        }
    }
    if (cli->n_modes == 0) {
        cli->modes[cli->n_modes++] = EPAC_MODE_ADAPTIVE;
        cli->modes[cli->n_modes++] = EPAC_MODE_ROBUST;
    }
    const char *bad = NULL;
    if (sil_plant_params_validate(&cli->mc.base, &bad) != 0) {
        return fail_usage("invalid base plant parameter '%s'", bad);
    }
    return 0;
}

/* ---- the runs ------------------------------------------------------------------- */

/* One mode's counts over the plants: runs (count) with an estimate out of
 * its bounds at some tick, a fault, a divergence, a clipped force, a final
 * alpha outside [0, 1]; the range of alpha over every run (dimensionless). */
typedef struct {
    uint64_t oob_runs;
    uint64_t fault_runs;
    uint64_t div_runs;
    uint64_t sat_runs;
    uint64_t end_out_runs;
    double alpha_lo;
    double alpha_hi;
} mode_tally_t;

/* What the runs leave for the report: rms[k * runs + i] the RMS error of
 * mode k on plant i (m/s, +inf when it diverged), fm[i] plant i's mass
 * factor, scratch room for one mode's column, tally[k] mode k's counts. */
typedef struct {
    double *rms;
    double *fm;
    double *scratch;
    mode_tally_t tally[MAX_MODES];
} mc_results_t;

/* The arrays for `runs` plants and n_modes modes, the tallies at zero; 0, or
 * 1 out of memory (printed, nothing left allocated). */
static int results_alloc(mc_results_t *res, uint64_t runs, int n_modes)
{
    res->rms = malloc(sizeof(double) * (size_t)runs * (size_t)n_modes);
    res->fm = malloc(sizeof(double) * (size_t)runs);
    res->scratch = malloc(sizeof(double) * (size_t)runs);
    if (res->rms == NULL || res->fm == NULL || res->scratch == NULL) {
        fprintf(stderr, PROG ": error: out of memory for %llu runs\n", (unsigned long long)runs);
        free(res->rms);
        free(res->fm);
        free(res->scratch);
        return 1;
    }
    for (int k = 0; k < MAX_MODES; k++) {
        res->tally[k] = (mode_tally_t){.alpha_lo = (double)INFINITY, .alpha_hi = -(double)INFINITY};
    }
    return 0;
}

static void results_free(mc_results_t *res)
{
    free(res->rms);
    free(res->fm);
    free(res->scratch);
}

/* One run into its mode's tally. */
static void tally_add(mode_tally_t *t, const sil_mc_result_t *r)
{
    t->oob_runs += (r->ticks_out_of_bounds > 0u);
    t->fault_runs += (r->faults > 0u);
    t->div_runs += r->diverged;
    t->sat_runs += (r->saturations > 0u);
    t->end_out_runs += !(r->alpha_final >= 0.0 && r->alpha_final <= 1.0);
    t->alpha_lo = fmin(t->alpha_lo, r->alpha_min);
    t->alpha_hi = fmax(t->alpha_hi, r->alpha_max);
}

/* The CSV's header line (the --help text describes the columns). */
static void csv_header(FILE *csv)
{
    fprintf(csv, "mode,index,m,sigma0,sigma1,sigma2,fc,fs,rms_m_per_s,max_m_per_s,"
                 "alpha_min,alpha_max,alpha_final,m_hat,sigma0_hat,fc_hat,sigma1_hat,sigma2_hat,"
                 "ticks,ticks_out_of_bounds,faults,saturations,diverged\n");
}

/* One CSV row: mode, plant index, its draw's factors, the run's figures. */
static void csv_row(FILE *csv, int mode, uint64_t index, const sil_mc_draw_t *draw,
                    const sil_mc_result_t *r)
{
    fprintf(csv, "%s,%llu", sil_mode_names[mode], (unsigned long long)index);
    for (int j = 0; j < SIL_MC_NPARAM; j++) {
        fprintf(csv, ",%.6f", draw->factor[j]);
    }
    fprintf(csv, ",%.9g,%.9g,%.6g,%.6g,%.6g", r->rms_err_m_per_s, r->max_err_m_per_s,
            r->alpha_min, r->alpha_max, r->alpha_final);
    for (int j = 0; j < EPAC_ROB_NPAR; j++) {
        fprintf(csv, ",%.6g", r->theta_final[j]);
    }
    fprintf(csv, ",%llu,%llu,%u,%u,%d\n", (unsigned long long)r->ticks,
            (unsigned long long)r->ticks_out_of_bounds, r->faults, r->saturations,
            r->diverged ? 1 : 0);
}

/* Every plant in every mode on scenario sc, into res (and a CSV row each
 * when csv is not NULL).  0, or 2 when a run cannot start (printed). */
static int run_all(const mc_cli_t *cli, const sil_scenario_t *sc, FILE *csv, mc_results_t *res)
{
    char err[512];
    for (uint64_t i = 0; i < cli->runs; i++) {
        const uint64_t index = cli->first + i;
        sil_mc_draw_t draw;
        sil_mc_draw(cli->mc.seed, index, cli->mc.spread, &draw);
        res->fm[i] = draw.factor[SIL_MC_M];
        for (int k = 0; k < cli->n_modes; k++) {
            epac_config_f32_t cfg = cli->fw;
            cfg.mode = (epac_mode_t)cli->modes[k];
            sil_mc_result_t r;
            if (sil_mc_run(&cli->mc, &cfg, sc, index, &r, err, sizeof(err)) != 0) {
                fprintf(stderr, PROG ": error: %s\n", err);
                return 2;
            }
            res->rms[(size_t)k * cli->runs + i] = r.diverged ? (double)INFINITY
                                                             : r.rms_err_m_per_s;
            tally_add(&res->tally[k], &r);
            if (csv != NULL) {
                csv_row(csv, cli->modes[k], index, &draw, &r);
            }
        }
    }
    return 0;
}

/* ---- the report ----------------------------------------------------------------- */

/* Mode k's row of the table: the RMS error's median, p95 and max over the
 * plants, the tally, and the medians of the plants with mass factor in
 * [0.9, 1.1] and in [0, 0.8]. */
static void print_mode_row(const mc_cli_t *cli, mc_results_t *res, int k)
{
    const size_t runs = (size_t)cli->runs;
    const double *x = &res->rms[(size_t)k * runs];
    const mode_tally_t *t = &res->tally[k];
    size_t c1 = 0;
    size_t c2 = 0;
    const double near = median_in_mass_bin(x, res->fm, runs, 0.9, 1.1, res->scratch, &c1);
    const double light = median_in_mass_bin(x, res->fm, runs, 0.0, 0.8, res->scratch, &c2);
    memcpy(res->scratch, x, sizeof(double) * runs);
    qsort(res->scratch, runs, sizeof(double), cmp_double);
    printf("%-9s %6llu %9.5f %9.5f %9.5f %8llu %7llu %6llu %8llu %7llu   [%7.4f, %7.4f] "
           "%9.5f %9.5f\n",
           sil_mode_names[cli->modes[k]], (unsigned long long)cli->runs,
           percentile(res->scratch, runs, 50.0), percentile(res->scratch, runs, 95.0),
           res->scratch[runs - 1], (unsigned long long)t->oob_runs,
           (unsigned long long)t->end_out_runs, (unsigned long long)t->fault_runs,
           (unsigned long long)t->div_runs, (unsigned long long)t->sat_runs, t->alpha_lo,
           t->alpha_hi, near, light);
}

/* The settings line, a row per mode, the notes on the columns. */
static void print_report(const mc_cli_t *cli, mc_results_t *res)
{
    const sil_mc_config_t *mc = &cli->mc;
    printf(PROG ": %s, %llu plants (seed %llu, first %llu), +/-%.0f %% on m sigma0 sigma1 "
           "sigma2 fc fs, sensor res %g m noise %g m/s, %g s at %g Hz, RMS over t >= %g s\n",
           cli->scenario, (unsigned long long)cli->runs, (unsigned long long)mc->seed,
           (unsigned long long)cli->first, 100.0 * mc->spread, mc->sensor_res_m,
           mc->sensor_noise_m_per_s, mc->duration_s, mc->rate_hz, mc->metrics.t_start_s);
    printf("%-9s %6s %9s %9s %9s %8s %7s %6s %8s %7s %19s %9s %9s\n", "mode", "runs",
           "rms med", "rms p95", "rms max", "out-of-b", "end-out", "faults", "diverged",
           "clipped", "alpha [min, max]", "med m~1", "med m<0.8");
    for (int k = 0; k < cli->n_modes; k++) {
        print_mode_row(cli, res, k);
    }
    printf("out-of-b: runs with an estimate outside its physical bounds at some tick "
           "(alpha outside [0, 1]; robust also\n  a parameter outside its box or "
           "|zhat| > z_ss max); end-out: runs whose final alpha is outside [0, 1];\n"
           "  clipped: runs where the force limit clipped; med m~1, med m<0.8: median "
           "rms of the runs with the plant's\n  mass factor in [0.9, 1.1] and in "
           "[0.7, 0.8]\n");
}

/* ---- main ----------------------------------------------------------------------- */

/* --csv's file, opened with its header line; NULL in *csv without --csv.
 * 0, or 1 when it cannot be opened (printed). */
static int open_csv(const char *path, FILE **csv)
{
    *csv = NULL;
    if (path == NULL) {
        return 0;
    }
    *csv = fopen(path, "w");
    if (*csv == NULL) {
        fprintf(stderr, PROG ": error: cannot write %s: %s\n", path, strerror(errno));
        return 1;
    }
    csv_header(*csv);
    return 0;
}

int main(int argc, char **argv)
{
    mc_cli_t cli;
    bool help = false;
    int status = parse_args(&cli, argc, argv, &help);
    if (status != 0 || help) {
        return status;
    }
    sil_scenario_t sc = {0};
    char err[512];
    if (sil_scenario_parse(cli.scenario, &sc, err, sizeof(err)) != 0) {
        fprintf(stderr, PROG ": error: %s\n", err);
        return 2;
    }
    FILE *csv = NULL;
    mc_results_t res;
    status = open_csv(cli.csv_path, &csv);
    if (status == 0) {
        status = results_alloc(&res, cli.runs, cli.n_modes);
        if (status != 0 && csv != NULL) {
            fclose(csv);
        }
    }
    if (status != 0) {
        sil_scenario_free(&sc);
        return status;
    }
    status = run_all(&cli, &sc, csv, &res);
    if (csv != NULL && fclose(csv) != 0 && status == 0) {
        fprintf(stderr, PROG ": error: cannot write %s\n", cli.csv_path);
        status = 1;
    }
    if (status == 0) {
        print_report(&cli, &res);
    }
    results_free(&res);
    sil_scenario_free(&sc);
    return status;
}
