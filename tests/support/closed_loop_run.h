/*
 * closed_loop_run.h - what the closed-loop test files (tests/test_closed_loop.c,
 * tests/test_closed_loop_robust.c) share: a whole SIL run (sil_run.h: the
 * in-process master, the drive, the SIL port, the plant) from a scenario
 * string, with the checks every such run must pass, and the bytes of a
 * run's trace for the determinism tests.  Failures are Unity failures of the
 * calling test.
 */
#ifndef CLOSED_LOOP_RUN_H
#define CLOSED_LOOP_RUN_H

#include <stddef.h>
#include "sil_run.h"

/** rc as the closed-loop tests start from: the defaults, then the paper's
 *  idealised drive (no force or velocity limit), in mode. */
void cl_config_paper(sil_run_config_t *rc, epac_mode_t mode);

/** Parse scenario, run rc over it, and check that the run neither diverged
 *  nor saw a sensor fault. */
void cl_run(const sil_run_config_t *rc, const char *scenario, sil_run_result_t *res);

/** Run rc over scenario with the trace written to a temporary file; its
 *  bytes (malloc'd, the caller frees) in *buf, their number returned; the
 *  run's result in *res unless res is NULL. */
size_t cl_trace_bytes(const sil_run_config_t *rc, const char *scenario, sil_run_result_t *res,
                      char **buf);

#endif /* CLOSED_LOOP_RUN_H */
