/*
 * sil_live.c - live SIL loop (see sil_live.h).
 *
 * Tick n starts at wall time t0 + n dt / rtf.  Between ticks the bus is
 * pumped (socketcand clients are served, SocketCAN frames read) until the
 * next deadline.  A tick that starts late is counted (overrun); the loop
 * never skips plant time, so the simulation stays exact and only the pacing
 * slips.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <string.h>
#include <time.h>
#include "epac_hal.h"
#include "sil_live.h"
#include "sil_plant.h"
#include "sil_port.h"

#define LIVE_POLL_MARGIN_S 2.0e-3

static volatile sig_atomic_t stop_requested;

static void on_signal(int sig)
{
    (void)sig;
    stop_requested = 1;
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

int sil_live(const sil_live_config_t *lc, FILE *announce, FILE *trace,
             sil_live_result_t *res, char *err, size_t err_len)
{
    memset(res, 0, sizeof(*res));
    const sil_run_config_t *rc = &lc->run;
    if (!(lc->rtf > 0.0) || !isfinite(lc->rtf) || !(lc->timeout_s >= 0.0) ||
        rc->bus_spec == NULL || !(rc->rate_hz > 0.0)) {
        snprintf(err, err_len, "live mode needs a bus, a rate > 0, rtf > 0 and timeout >= 0");
        return -1;
    }
    const double dt = 1.0 / rc->rate_hz;
    epac_config_f32_t fw;
    sil_world_t world;
    sil_metrics_t metrics;
    if (sil_run_prepare(rc, &fw, &world, &metrics, err, err_len) != 0) {
        return -1;
    }
    sil_bus_t *bus = NULL;
    if (sil_bus_open(&bus, rc->bus_spec, rc->bus_log_path, err, err_len) != 0) {
        return -1;
    }
    sil_port_t port = {.world = &world, .bus = bus, .bus_ep = sil_bus_attach(bus)};
    sil_port_bind(&port);
    epac_drive_t drive;
    epac_param_id_t bad_param = EPAC_PARAM_NONE;
    epac_status_t st = epac_drive_init(&drive, &fw, &rc->drive, &bad_param);
    if (st != EPAC_OK || port.bus_ep < 0) {
        const epac_param_info_t *info = epac_param_info(bad_param);
        snprintf(err, err_len, "invalid firmware parameter '%s': %s",
                 info ? info->name : "drive setting", epac_status_str(st));
        sil_port_bind(NULL);
        sil_bus_close(bus);
        return -1;
    }
    res->port = sil_bus_port(bus);

    struct sigaction sa;
    memset(&sa, 0, sizeof(sa));
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    struct sigaction old_int;
    struct sigaction old_term;
    sigaction(SIGINT, &sa, &old_int);
    sigaction(SIGTERM, &sa, &old_term);
    signal(SIGPIPE, SIG_IGN);   /* a socketcand client may vanish */
    stop_requested = 0;

    if (announce != NULL) {
        fprintf(announce, "epac-sil: live on %s node %u", rc->bus_spec, (unsigned)rc->drive.node_id);
        if (res->port != 0u) {
            fprintf(announce, " port %u", res->port);
        }
        fprintf(announce, " (%.0f Hz, rtf %g)\n", rc->rate_hz, lc->rtf);
        fflush(announce);
    }
    if (trace != NULL) {
        fprintf(trace, "%s\n", sil_trace_header);
    }

    const double period_wall = dt / lc->rtf;
    const double t0 = mono_s();
    int rc_out = 0;
    for (uint64_t n = 0; !stop_requested; n++) {
        const double deadline = t0 + (double)n * period_wall;
        double now = mono_s();
        /* wait for the deadline: a long wait is spent in the bus's own poll
         * (it wakes on traffic and serves socketcand clients), the last
         * LIVE_POLL_MARGIN_S asleep; at 1 kHz that is one wake-up a tick */
        while (now < deadline && !stop_requested) {
            const double wait_s = deadline - now;
            if (wait_s > LIVE_POLL_MARGIN_S) {
                (void)sil_bus_pump(bus, (int)((wait_s - LIVE_POLL_MARGIN_S) * 1e3));
            } else {
                sleep_until(deadline);
            }
            now = mono_s();
        }
        if (now - deadline > 0.5 * period_wall) {
            res->overruns++;
        }
        if (now - deadline > res->late_max_s) {
            res->late_max_s = now - deadline;
        }
        if (lc->timeout_s > 0.0 && now - t0 >= lc->timeout_s) {
            break;
        }

        const double t = (double)n * dt;
        (void)sil_bus_pump(bus, 0);
        (void)epac_drive_tick(&drive);
        (void)sil_bus_pump(bus, 0);

        const sil_plant_state_t *ps = sil_world_state(&world);
        const epac_comp_out_f32_t *out = &drive.app.comp.out;
        const double vd = (double)drive.app.vd_used_m_per_s;
        const double u = port.u_cmd_n;
        if (drive.state == EPAC_STATE_OPERATION_ENABLED) {
            const sil_metrics_sample_t ms = {
                .t_s = t, .v_m_per_s = ps->v_m_per_s, .vd_m_per_s = vd, .z_m = ps->z_m,
                .zhat_m = (double)out->zhat_m, .alpha_hat = (double)out->alpha_hat,
                .u_n = u, .time_since_edge_s = INFINITY,
            };
            (void)sil_metrics_add(&metrics, &ms);
        }
        if (trace != NULL && n % rc->decimate == 0u) {
            if (sil_trace_row(trace, t, vd, (double)drive.app.vd_dot_m_per_s2, &world, u,
                              out) != 0) {
                snprintf(err, err_len, "cannot write the trace");
                rc_out = -1;
                break;
            }
            res->run.trace_rows++;
        }
        if (sil_world_advance(&world, u, dt) != 0) {
            snprintf(err, err_len, "world refused the force %g N at t = %g s", u, t);
            rc_out = -1;
            break;
        }
        sil_port_advance_clock(&port, dt);
        res->run.ticks++;
    }
    res->wall_s = mono_s() - t0;
    sigaction(SIGINT, &old_int, NULL);
    sigaction(SIGTERM, &old_term, NULL);

    (void)sil_metrics_result(&metrics, &res->run.metrics);
    res->run.app = drive.app.counters;
    res->run.comp = drive.app.comp.counters;
    res->run.adapt_frozen = drive.app.comp.adapt.frozen_count;
    res->run.x_final_m = sil_world_state(&world)->x_m;
    res->run.drive = drive.counters;
    res->run.final_state = drive.state;
    res->run.final_fault = drive.fault;
    (void)sil_bus_pump(bus, 0);
    sil_bus_stats(bus, &res->run.bus);
    sil_bus_close(bus);
    sil_port_bind(NULL);
    return rc_out;
}
