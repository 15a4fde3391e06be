/*
 * sil_live.h - live SIL: the drive firmware and the plant paced to wall time
 * on a real bus (SocketCAN, or the socketcand server), waiting for an outside
 * master (epac-master, cansend, ...), until a signal or a timeout.
 *
 * Keeping time: plant time equals wall time (times rtf).  When the host
 * falls a whole period or more behind (a stall: the process was descheduled,
 * the disk was slow), the firmware does not catch up with a burst of ticks,
 * as no MCU would: the missed periods pass for the plant with the force
 * held (sil_session_skip), they are counted, and after a stall of 5 periods
 * or more the metrics leave out metrics.edge_window seconds (as the log
 * analysis leaves out a stall); then ticks resume on the wall-clock grid.
 * With keep_step (--keep-step) nothing is skipped: a host a period or more
 * behind shifts the schedule by what it lost, so the session runs late,
 * slower than rtf, but the drive sees every period the plant lives through
 * (what an identification against the drive's clock needs on a loaded
 * host); the shifts are counted.
 */
#ifndef SIL_LIVE_H
#define SIL_LIVE_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include "sil_run.h"

/** Fault events kept with their time (the count goes on past them). */
#define SIL_LIVE_FAULT_EVENTS 16u

/** One fault event of a live session: the drive's fault code became
 *  non-zero (or changed), or it entered QuickStopActive. */
typedef struct {
    double t_s;                 /* simulated time of the first tick that showed it, s */
    uint8_t state;              /* epac_drive_state_t at that tick */
    uint8_t fault;              /* epac_fault_t at that tick (0 for an emergency stop) */
} sil_live_fault_t;

typedef struct {
    sil_run_config_t run;       /* firmware, world, metrics, drive, bus spec and log */
    double rtf;                 /* real-time factor: simulated s per wall s (1 = real time) */
    double timeout_s;           /* stop after this wall time, s; 0 = only on a signal */
    bool keep_step;             /* a host behind runs late (the schedule shifts) instead of
                                   stalling the drive: the plant and the drive keep in step */
} sil_live_config_t;

typedef struct {
    sil_run_result_t run;       /* the batch figures, over the live run */
    uint64_t overruns;          /* ticks that started more than half a period late, count */
    uint64_t stalls;            /* times the host fell a whole period or more behind, count */
    uint64_t missed_ticks;      /* firmware ticks those stalls cost (the plant ran on with
                                   the force held; sil_session_skip), count */
    double stall_max_s;         /* longest stall, s */
    uint64_t stalls_left_out;   /* stalls of 5 periods or more, after which the metrics
                                   left metrics.edge_window out, count */
    double late_max_s;          /* largest lateness of a tick start, s */
    uint64_t shifts;            /* keep_step: times the schedule shifted, count */
    double shifted_s;           /* keep_step: wall time the schedule shifted by in all, s */
    double wall_s;              /* wall time of the run, s */
    unsigned port;              /* socketcand: the TCP port */
    const char *ended_by;       /* what ended the session: "SIGINT", "SIGTERM", "timeout",
                                   "error" (a static string) */
    int ended_by_pid;           /* for a signal: the process that sent it (0: unknown) */
    uint64_t fault_events;      /* fault events of the session (sil_live_fault_t), count */
    sil_live_fault_t faults[SIL_LIVE_FAULT_EVENTS]; /* the first of them, in order */
} sil_live_result_t;

/** Run live.  `announce` gets one line once the bus is up ("epac-sil: live
 *  on BUS node N [port P]"), flushed, so a test or script can wait for it.
 *  Stops on SIGINT/SIGTERM or after timeout_s.  trace may be NULL.
 *  Returns SIL_OK (the drive's faults are events of a live session: each
 *  one in res->fault_events and res->faults, the first in first_fault_t_s
 *  and in res->run.reason), SIL_ERR_CONFIG / SIL_ERR_IO with err
 *  set, or SIL_ERR_FAULT when the simulated state went non-finite. */
sil_status_t sil_live(const sil_live_config_t *lc, FILE *announce, FILE *trace,
                      sil_live_result_t *res, char *err, size_t err_len);

#endif /* SIL_LIVE_H */
