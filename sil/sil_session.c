/*
 * sil_session.c - the SIL fixture and its one step (see sil_session.h).
 */
#include <math.h>
#include <string.h>
#include "epac_hal.h"
#include "sil_plant.h"
#include "sil_session.h"

const char sil_trace_header[] = "t,vd,vd_dot,v,u,z,zhat,vhat,alpha,ahat";

sil_status_t sil_session_open(sil_session_t *s, const sil_run_config_t *rc, FILE *trace,
                              char *err, size_t err_len)
{
    memset(s, 0, sizeof(*s));
    const sil_status_t ck = sil_run_check(rc, err, err_len);
    if (ck != SIL_OK) {
        return ck;
    }
    s->rc = rc;
    s->dt_s = 1.0 / rc->rate_hz;
    s->trace = trace;
    s->first_fault_t_s = NAN;
    /* validated by sil_run_check: these cannot fail */
    (void)sil_world_init(&s->world, &rc->world, NULL);
    (void)sil_metrics_init(&s->metrics, &rc->metrics, NULL);
    s->port.world = &s->world;
    if (rc->bus_spec != NULL) {
        if (sil_bus_open(&s->bus, rc->bus_spec, rc->bus_log_path, err, err_len) != 0) {
            return SIL_ERR_IO;
        }
        s->port.bus = s->bus;
        s->port.bus_ep = sil_bus_attach(s->bus);
        sil_bus_set_clock(s->bus, 0.0);
    }
    sil_port_bind(&s->port);

    /* the firmware's period is the float nearest to the SIL's exact one */
    epac_config_f32_t fw = rc->fw;
    fw.dt_s = (float)s->dt_s;
    epac_param_id_t bad = EPAC_PARAM_NONE;
    epac_status_t st = epac_hal_init();
    if (st == EPAC_OK) {
        st = epac_drive_init(&s->drive, &fw, &rc->drive, &bad);
    }
    if (st != EPAC_OK || (s->bus != NULL && s->port.bus_ep < 0)) {
        const epac_param_info_t *info = epac_param_info(bad);
        snprintf(err, err_len, "invalid firmware parameter '%s': %s",
                 info ? info->name : "?", epac_status_str(st));
        sil_port_bind(NULL);
        if (s->bus != NULL) {
            sil_bus_close(s->bus);
        }
        return SIL_ERR_CONFIG;
    }
    epac_drive_settings(&s->drive, &s->settings_start);
    epac_drive_status(&s->drive, &s->status);
    if (trace != NULL && fprintf(trace, "%s\n", sil_trace_header) < 0) {
        snprintf(err, err_len, "cannot write the trace");
        sil_port_bind(NULL);
        if (s->bus != NULL) {
            sil_bus_close(s->bus);
        }
        return SIL_ERR_IO;
    }
    return SIL_OK;
}

double sil_session_time_s(const sil_session_t *s)
{
    return (double)(s->ticks + s->skipped) * s->dt_s;
}

/* The plant's state went non-finite: say so. */
static sil_status_t check_finite(sil_session_t *s, double t, char *err, size_t err_len)
{
    const sil_plant_state_t *ps = sil_world_state(&s->world);
    if (!isfinite(ps->v_m_per_s) || !isfinite(ps->z_m) || !isfinite(ps->x_m)) {
        s->nonfinite = true;
        snprintf(err, err_len, "the plant's state became non-finite at t = %g s", t);
        return SIL_ERR_FAULT;
    }
    return SIL_OK;
}

sil_status_t sil_session_skip(sil_session_t *s, uint64_t n, char *err, size_t err_len)
{
    for (uint64_t i = 0; i < n; i++) {
        const double t = sil_session_time_s(s);
        if (s->bus != NULL) {
            sil_bus_set_clock(s->bus, t);
        }
        if (sil_port_advance(&s->port, s->dt_s) != 0) {
            s->nonfinite = true;
            snprintf(err, err_len, "the world refused the force %g N at t = %g s",
                     s->port.u_cmd_n, t);
            return SIL_ERR_FAULT;
        }
        s->skipped++;
        const sil_status_t st = check_finite(s, t, err, err_len);
        if (st != SIL_OK) {
            return st;
        }
    }
    return SIL_OK;
}

/* One trace.csv row (sil_trace_header's columns) for time t_s: the set-point,
 * the world's true state, the force and the drive's estimates. */
static int trace_row(FILE *trace, double t_s, double vd, double vd_dot, const sil_world_t *world,
                     const epac_drive_status_t *st)
{
    const sil_plant_state_t *ps = sil_world_state(world);
    const double alpha = sil_alpha(&world->cfg.plant, ps->z_m, ps->v_m_per_s);
    return (fprintf(trace, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", t_s, vd,
                    vd_dot, ps->v_m_per_s, (double)st->u_n, ps->z_m, (double)st->zhat_m,
                    (double)st->vhat_m_per_s, alpha, (double)st->alpha_hat) < 0)
               ? -1
               : 0;
}

sil_status_t sil_session_step(sil_session_t *s, double vd_ref, double vd_dot_ref,
                              double time_since_edge_s, char *err, size_t err_len)
{
    const double t = sil_session_time_s(s);
    if (s->bus != NULL) {
        sil_bus_set_clock(s->bus, t);
        (void)sil_bus_pump(s->bus, 0);
    }
    (void)epac_drive_tick(&s->drive);   /* faults are in its status */
    if (s->bus != NULL) {
        (void)sil_bus_pump(s->bus, 0);
    }
    epac_drive_status(&s->drive, &s->status);
    const epac_drive_status_t *st = &s->status;
    if ((double)st->u_n != s->port.u_cmd_n) {
        s->report_mismatch++;   /* what the drive reports must be what it does */
    }
    if (isnan(s->first_fault_t_s) &&
        (st->state == EPAC_STATE_FAULT || st->state == EPAC_STATE_QUICK_STOP_ACTIVE)) {
        s->first_fault_t_s = t;
    }

    const double vd = isnan(vd_ref) ? (double)st->vd_m_per_s : vd_ref;
    const double vd_dot = isnan(vd_ref) ? (double)st->vd_dot_m_per_s2 : vd_dot_ref;
    const sil_plant_state_t *ps = sil_world_state(&s->world);
    if (st->state == EPAC_STATE_OPERATION_ENABLED) {
        const sil_metrics_sample_t ms = {
            .t_s = t,
            .v_m_per_s = ps->v_m_per_s,
            .vd_m_per_s = vd,
            .z_m = ps->z_m,
            .zhat_m = (double)st->zhat_m,
            .alpha_hat = (double)st->alpha_hat,
            .u_n = (double)st->u_n,
            .time_since_edge_s = time_since_edge_s,
        };
        (void)sil_metrics_add(&s->metrics, &ms);
    }
    if (s->trace != NULL && s->ticks % s->rc->decimate == 0u) {
        if (trace_row(s->trace, t, vd, vd_dot, &s->world, st) != 0) {
            snprintf(err, err_len, "cannot write the trace");
            return SIL_ERR_IO;
        }
        s->trace_rows++;
    }
    if (sil_port_advance(&s->port, s->dt_s) != 0) {
        s->nonfinite = true;
        snprintf(err, err_len, "the world refused the force %g N at t = %g s", s->port.u_cmd_n, t);
        return SIL_ERR_FAULT;
    }
    s->ticks++;
    return check_finite(s, t, err, err_len);
}

void sil_session_close(sil_session_t *s, sil_run_result_t *res)
{
    (void)sil_metrics_result(&s->metrics, &res->metrics);
    res->drive = s->status;
    res->settings_start = s->settings_start;
    epac_drive_settings(&s->drive, &res->settings_end);
    res->ticks = s->ticks;
    res->trace_rows = s->trace_rows;
    res->report_mismatch = s->report_mismatch;
    res->first_fault_t_s = s->first_fault_t_s;
    res->x_final_m = sil_world_state(&s->world)->x_m;
    if (s->bus != NULL) {
        (void)sil_bus_pump(s->bus, 0);
        sil_bus_stats(s->bus, &res->bus);
        sil_bus_close(s->bus);
        s->bus = NULL;
    }
    sil_port_bind(NULL);
}
