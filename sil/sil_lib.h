/*
 * sil_lib.h - the SIL as a shared library (build/host/libepacsil.so, the
 * same objects as epac-sil) for the Python binding epac_tools.sil (ctypes).
 *
 * A run is given as epac-sil's argument list and parsed by epac-sil's own
 * parser (sil_cli.h), so the same arguments mean the same run, with the
 * same error messages.  The run is epac-sil's batch run (sil_run), without
 * files: the trace rows are kept in memory as the doubles trace.csv prints,
 * and summary.json's text (sil_summary_write) is kept as a string.
 *
 * One simulation at a time per process: the HAL port behind the firmware
 * is a process-global binding (sil_port_bind), and so are this library's
 * result buffers.  A call while another is running (from another thread)
 * is refused with SIL_ERR_IO and says so.
 */
#ifndef SIL_LIB_H
#define SIL_LIB_H

#include <stddef.h>
#include <stdint.h>

/** The version of this interface; the binding refuses a library whose
 *  version differs from the one it was written for. */
#define SIL_LIB_ABI_VERSION 2

/** SIL_LIB_ABI_VERSION of the library. */
int sil_lib_abi_version(void);

/** trace.csv's header line (sil_trace_header), the trace's column names. */
const char *sil_lib_trace_header(void);

/** Parse and check argv as epac-sil would (argv[0] is the program), without
 *  running: sil_status_t SIL_OK, or SIL_ERR_CONFIG with epac-sil's message
 *  in err.  --live, --out and --help are epac-sil's, not the library's, and
 *  are refused. */
int sil_lib_check(int argc, const char *const *argv, char *err, size_t err_len);

/** Run argv as epac-sil's batch run (no bus.log, no files).  with_trace: keep
 *  the trace rows (sil_lib_trace).  Returns sil_status_t: SIL_OK; SIL_ERR_FAULT
 *  (the run ran but faulted or went non-finite; err says why, the summary
 *  and trace are there); SIL_ERR_CONFIG or SIL_ERR_IO (nothing meaningful
 *  ran; err says why; no summary). */
int sil_lib_run(int argc, const char *const *argv, int with_trace, char *err, size_t err_len);

/** summary.json's text of the last run that ran, or NULL.  Valid until the
 *  next sil_lib_run or sil_lib_release. */
const char *sil_lib_summary(void);

/** The trace of the last run that ran with with_trace: *rows rows of
 *  SIL_TRACE_COLUMNS doubles each, row after row, or NULL (*rows = 0).
 *  Valid until the next sil_lib_run or sil_lib_release. */
const double *sil_lib_trace(uint64_t *rows);

/** Free the last run's summary and trace. */
void sil_lib_release(void);

/* ---- the firmware's parameter validation, without a run (sil_validate.c) ---- */

/** The figures of the coupled bounds that sil_lib_validate fills (each one
 *  beside the bound epac_config_validate_f32 holds it to). */
enum {
    SIL_LIB_FIG_K_DT = 0,          /**< k dt, <= 1 */
    SIL_LIB_FIG_OBSERVER_STEP = 1, /**< the observer's dt |M(q)|_inf, <= 2 */
    SIL_LIB_FIG_ADAPT_LOOP = 2,    /**< the adaptation loop number N_a, < 1 */
    SIL_LIB_FIG_ROB_LO_DT = 3,     /**< rob_lo dt, <= 1 */
    SIL_LIB_FIG_KI_DT2 = 4,        /**< k_i dt^2, < SIL_LIB_FIG_KI_BOUND */
    SIL_LIB_FIG_KI_BOUND = 5,      /**< 4 - 2 k dt */
    SIL_LIB_FIG_SPEED_BOUND = 6,   /**< V_M the bounds assume [m/s] */
    SIL_LIB_FIG_DT = 7,            /**< the period validated [s] */
    SIL_LIB_FIGURES = 8
};

/** The firmware's parameter table entry of name: its id (> 0), or -1 when no
 *  parameter has that name.  Any out pointer may be NULL; unit and doc are
 *  the table's own strings; value_default is the firmware's default. */
int sil_lib_param_info(const char *name, const char **unit, const char **doc, double *min,
                       double *max, unsigned *flags, double *value_default);

/** The drive's validation of its defaults with the n values names[i] =
 *  values[i] (SI units, the parameter table's names) written over them in
 *  order: each value through epac_settings_set (its range), then the whole
 *  through epac_settings_validate (the couplings, the stability bounds).
 *  Returns epac_status_t (0 = EPAC_OK); else bad gets the refused
 *  parameter's name and err the reason.  figures (may be NULL) gets the
 *  SIL_LIB_FIG_* figures of the settings once every value is in. */
int sil_lib_validate(int n, const char *const *names, const double *values, char *bad,
                     size_t bad_len, double figures[SIL_LIB_FIGURES], char *err, size_t err_len);

#endif /* SIL_LIB_H */
