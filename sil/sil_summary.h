/*
 * sil_summary.h - DIR/summary.json of an epac-sil run: the run's identity,
 * its outcome, the metrics, the drive's counters (from its status
 * snapshot), the plant's end-stop hits, the bus's, the live figures, and
 * every parameter at the start and in force at the end (a CAN ParamWrite
 * during a live run changes the second).  docs/sil.md "Outputs" documents the
 * keys.
 */
#ifndef SIL_SUMMARY_H
#define SIL_SUMMARY_H

#include <stdint.h>
#include <stdio.h>
#include "sil_live.h"
#include "sil_run.h"

typedef struct {
    const char *scenario;           /* the scenario spec, or "live" */
    const sil_run_config_t *rc;     /* the run's config */
    uint64_t seed;                  /* sensor noise seed */
    const sil_run_result_t *res;    /* the result */
    const sil_live_result_t *live;  /* live figures, or NULL for a batch run */
} sil_summary_t;

/** Write the summary to f.  0, or -1 on a write error. */
int sil_summary_write(FILE *f, const sil_summary_t *s);

/** The name of a run status in summary.json ("ok", "io-error",
 *  "config-error", "fault"). */
const char *sil_status_str(sil_status_t st);

#endif /* SIL_SUMMARY_H */
