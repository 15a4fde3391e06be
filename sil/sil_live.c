/*
 * sil_live.c - live SIL loop (see sil_live.h).
 *
 * Tick n starts at wall time t0 + n dt / rtf.  Between ticks the bus is
 * pumped (socketcand clients are served, SocketCAN frames read) until the
 * next deadline.  A tick that starts more than half a period late is counted
 * (overrun); one a whole period or more behind is a stall, whose missed
 * periods the plant runs through with the force held (sil_live.h).  The loop
 * body is the session step (sil_session.c), the same as the batch run's.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <string.h>
#include <time.h>
#include <stdio.h>
#include "epac/epac_hal.h"
#include "sil_bus_socketcand.h"
#include "sil_live.h"
#include "sil_plant.h"
#include "sil_session.h"

#define LIVE_POLL_MARGIN_S 2.0e-3
/* A stall of at least this many periods disturbs the loop enough to leave
 * metrics.edge_window seconds after it out of the metrics.  With the force
 * held over a gap T the error grows like |v̈_d| T^2 / 2: 2 mm/s for the
 * paper's sine after 2 ms, 0.1 m/s after 15 ms; shorter gaps are jitter. */
#define LIVE_STALL_LEFT_OUT_TICKS 5u

static volatile sig_atomic_t stop_requested;

static volatile sig_atomic_t stop_sender;   /* the pid that sent it (si_pid) */

static void on_signal(int sig, siginfo_t *info, void *ctx)
{
    (void)ctx;
    stop_sender = (info != NULL) ? (sig_atomic_t)info->si_pid : 0;
    stop_requested = sig;
}

/* A fault event at this step (sil_live.h): the fault code became non-zero
 * or changed, or the drive entered QuickStopActive; kept in res. */
static void watch_faults(const sil_session_t *s, double t_s, epac_fault_t *last_fault,
                         epac_drive_state_t *last_state, sil_live_result_t *res)
{
    const epac_fault_t f = (epac_fault_t)s->status.fault;
    const epac_drive_state_t st = (epac_drive_state_t)s->status.state;
    const bool fault_event = f != EPAC_FAULT_NONE && f != *last_fault;
    const bool stop_event = st == EPAC_STATE_QUICK_STOP_ACTIVE && *last_state != st &&
                            f == EPAC_FAULT_NONE;
    if (fault_event || stop_event) {
        if (res->fault_events < SIL_LIVE_FAULT_EVENTS) {
            sil_live_fault_t *e = &res->faults[res->fault_events];
            e->t_s = t_s;
            e->state = (uint8_t)st;
            e->fault = (uint8_t)f;
        }
        res->fault_events++;
    }
    *last_fault = f;
    *last_state = st;
}

static double mono_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void sleep_until(double t_s)
{
    struct timespec ts;
    ts.tv_sec = (time_t)floor(t_s);
    ts.tv_nsec = (long)((t_s - floor(t_s)) * 1e9);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
        if (stop_requested) {
            return;
        }
    }
}

sil_status_t sil_live(const sil_live_config_t *lc, FILE *announce, FILE *trace,
                      sil_live_result_t *res, char *err, size_t err_len)
{
    memset(res, 0, sizeof(*res));
    res->run.first_fault_t_s = NAN;
    res->run.first_end_stop_t_s = NAN;
    const sil_run_config_t *rc = &lc->run;
    if (!(lc->rtf > 0.0) || !isfinite(lc->rtf) || !(lc->timeout_s >= 0.0) ||
        rc->bus_spec == NULL || strcmp(rc->bus_spec, "inproc") == 0) {
        snprintf(err, err_len, "live mode needs a bus (socketcan or socketcand), rtf > 0 "
                 "and timeout >= 0");
        res->run.status = SIL_ERR_CONFIG;
        return SIL_ERR_CONFIG;
    }
    sil_session_t s;
    /* the clients are programs on the wall clock: stamp their frames with it */
    sil_bus_socketcand_wall_stamps(true);
    sil_status_t st = sil_session_open(&s, rc, trace, err, err_len);
    if (st != SIL_OK) {
        sil_bus_socketcand_wall_stamps(false);
        res->run.status = st;
        return st;
    }
    epac_fault_t last_fault = EPAC_FAULT_NONE;
    epac_drive_state_t last_state = EPAC_STATE_SWITCH_ON_DISABLED;
    res->port = sil_bus_port(s.bus);

    struct sigaction sa;
    memset(&sa, 0, sizeof(sa));
    sa.sa_sigaction = on_signal;
    sa.sa_flags = SA_SIGINFO;
    sigemptyset(&sa.sa_mask);
    struct sigaction old_int;
    struct sigaction old_term;
    sigaction(SIGINT, &sa, &old_int);
    sigaction(SIGTERM, &sa, &old_term);
    signal(SIGPIPE, SIG_IGN);   /* a socketcand client may vanish */
    stop_requested = 0;
    stop_sender = 0;

    if (announce != NULL) {
        fprintf(announce, "epac-sil: live on %s node %u", rc->bus_spec, (unsigned)rc->drive.node_id);
        if (res->port != 0u) {
            fprintf(announce, " port %u", res->port);
        }
        fprintf(announce, " (%.0f Hz, rtf %g)\n", rc->rate_hz, lc->rtf);
        fflush(announce);
    }

    const double period_wall = s.dt_s / lc->rtf;
    const double t_start = mono_s();
    double t0 = t_start;              /* the schedule's origin (keep_step shifts it) */
    double stall_end_t = -INFINITY;   /* simulated time the last stall ended, s */
    for (uint64_t n = 0; !stop_requested && st == SIL_OK; n++) {
        const double deadline = t0 + (double)n * period_wall;
        double now = mono_s();
        /* wait for the deadline: a long wait is spent in the bus's own poll
         * (it wakes on traffic and serves socketcand clients), the last
         * LIVE_POLL_MARGIN_S asleep; at 1 kHz that is one wake-up a tick */
        while (now < deadline && !stop_requested) {
            const double wait_s = deadline - now;
            if (wait_s > LIVE_POLL_MARGIN_S) {
                (void)sil_bus_pump(s.bus, (int)((wait_s - LIVE_POLL_MARGIN_S) * 1e3));
            } else {
                sleep_until(deadline);
            }
            now = mono_s();
        }
        if (lc->timeout_s > 0.0 && now - t_start >= lc->timeout_s) {
            res->ended_by = "timeout";
            break;
        }
        /* a whole period or more behind: the missed periods pass for the
         * plant only (see sil_live.h), then this tick runs on the grid */
        const uint64_t due = (uint64_t)floor((now - t0) / period_wall);
        if (due > n && lc->keep_step) {
            /* run this tick now, and the schedule from it */
            const double shift = (double)(due - n) * period_wall;
            t0 += shift;
            res->shifts++;
            res->shifted_s += shift;
        } else if (due > n) {
            const uint64_t missed = due - n;
            res->stalls++;
            res->missed_ticks += missed;
            if ((double)missed * period_wall > res->stall_max_s) {
                res->stall_max_s = (double)missed * period_wall;
            }
            st = sil_session_skip(&s, missed, err, err_len);
            n = due;
            if (missed >= LIVE_STALL_LEFT_OUT_TICKS) {
                res->stalls_left_out++;
                stall_end_t = sil_session_time_s(&s);
            }
            if (st != SIL_OK) {
                break;
            }
        }
        const double late = now - (t0 + (double)n * period_wall);
        if (late > 0.5 * period_wall) {
            res->overruns++;
        }
        if (late > res->late_max_s) {
            res->late_max_s = late;
        }
        /* the set-point the drive uses is the reference (NAN); the metrics
         * treat the end of a stall like a square wave's edge */
        const double t = sil_session_time_s(&s);
        st = sil_session_step(&s, NAN, NAN, t - stall_end_t, err, err_len);
        watch_faults(&s, t, &last_fault, &last_state, res);
    }
    res->wall_s = mono_s() - t_start;
    if (stop_requested == SIGINT || stop_requested == SIGTERM) {
        res->ended_by = (stop_requested == SIGINT) ? "SIGINT" : "SIGTERM";
        res->ended_by_pid = (int)stop_sender;
    } else if (st != SIL_OK) {
        res->ended_by = "error";
    }
    sigaction(SIGINT, &old_int, NULL);
    sigaction(SIGTERM, &old_term, NULL);
    sil_session_close(&s, &res->run);
    sil_bus_socketcand_wall_stamps(false);
    /* a live drive's faults are events of the session (a master that stops
     * trips the watchdog), and so are the plant's end-stop hits (the master
     * drove it there; summary.json counts them); only an I/O error or a
     * non-finite state ends it */
    if (st == SIL_ERR_FAULT) {
        snprintf(res->run.reason, sizeof(res->run.reason), "%s", err);
    } else if (res->fault_events > 0u) {
        /* the session ran (status ok), and the reason says what happened */
        const sil_live_fault_t *e = &res->faults[0];
        snprintf(res->run.reason, sizeof(res->run.reason),
                 "the drive went to %s (%s) at t = %.6g s; %llu fault event(s) in the session",
                 epac_drive_state_str((epac_drive_state_t)e->state),
                 epac_drive_fault_str((epac_fault_t)e->fault), e->t_s,
                 (unsigned long long)res->fault_events);
    }
    res->run.status = st;
    return st;
}
