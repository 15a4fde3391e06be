/*
 * sil_cli.h - epac-sil's command line as functions: the option table, argv
 * parsed into a run config, and the checks made before anything runs (the
 * whole config, the scenario against the drive).  epac-sil (sil_main.c) and
 * the shared library for Python (sil_lib.c) both go through them, so one
 * argument list means one run, with one set of error messages, in both.
 */
#ifndef SIL_CLI_H
#define SIL_CLI_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include "sil_pil.h"
#include "sil_run.h"
#include "sil_scenario.h"

/** The modes' names, as --mode and summary.json spell them. */
extern const char *const sil_mode_names[EPAC_MODE_COUNT];

/** What an argument list says. */
typedef struct {
    sil_run_config_t rc;    /* the run (defaults, then every option in order) */
    const char *scenario;   /* the scenario spec ("sine"; points into argv) */
    const char *out_dir;    /* --out (default "epac-sil-out") */
    uint64_t seed;          /* --seed, the sensor noise seed (default 1) */
    bool live;              /* --live */
    bool help;              /* --help or -h was given: print the usage, run nothing */
    bool out_given;         /* --out was given */
    double rtf;             /* --rtf, live real-time factor (default 1) */
    bool keep_step;         /* --keep-step: live, run late rather than stall the drive */
    double timeout_s;       /* --timeout, live wall seconds, 0 = none */
    bool pil_given;         /* --pil, --pil-elf or --pil-icount: rc.pil points at pil */
    sil_pil_config_t pil;   /* the PIL target's settings (sil_pil.h) */
} sil_cli_t;

/** Parse argv[1..argc-1] (argv[0] is the program) as epac-sil does.  SIL_OK,
 *  or SIL_ERR_CONFIG with the message in err (epac-sil prints it after
 *  "epac-sil: error: ").  Pointers in cli point into argv. */
sil_status_t sil_cli_parse(sil_cli_t *cli, int argc, const char *const *argv, char *err,
                           size_t err_len);

/** The checks between parsing and running: the whole config
 *  (sil_run_check), --live's bus, the scenario parsed into sc (left empty
 *  for --live) and fitted to the drive (|v_d| within v_max and the DBC's
 *  SetVelocity range, |v_d'| within its range).  SIL_OK, or SIL_ERR_CONFIG
 *  with the message in err and sc empty.  The caller frees sc
 *  (sil_scenario_free). */
sil_status_t sil_cli_prepare(const sil_cli_t *cli, sil_scenario_t *sc, char *err,
                             size_t err_len);

/** epac-sil --help. */
void sil_cli_usage(FILE *f);

/** Strict number parsing, as every option of epac-sil and epac-mc takes a
 *  number: the whole string, no leading blanks, finite.  false (and *out
 *  untouched) otherwise. */
bool sil_cli_parse_double(const char *s, double *out);

#endif /* SIL_CLI_H */
