/*
 * sil_session.c - the SIL fixture and its one step (see sil_session.h).
 */
#include <math.h>
#include <string.h>
#include "epac/epac_hal.h"
#include "sil_plant.h"
#include "sil_session.h"

const char sil_trace_header[] = "t,vd,vd_dot,v,u,z,zhat,vhat,alpha,ahat,x_m";

static sil_status_t write_header(FILE *trace, char *err, size_t err_len)
{
    if (trace != NULL && fprintf(trace, "%s\n", sil_trace_header) < 0) {
        snprintf(err, err_len, "cannot write the trace");
        return SIL_ERR_IO;
    }
    return SIL_OK;
}

/* The PIL target: the MCU starts the drive with these settings (the same
 * the local target's epac_node_init gets) and the SIL actuator's limit
 * (what the SIL port's epac_hal_motor_force_limit_n says). */
static sil_status_t open_pil(sil_session_t *s, const epac_config_f32_t *fw, FILE *trace,
                             char *err, size_t err_len)
{
    const epac_settings_t want = {.comp = *fw, .drive = s->dcfg};
    const double act_max = s->world.cfg.actuator.force_max_n;
    const float limit = (act_max > 0.0) ? (float)act_max : INFINITY;
    bool config = false;
    sil_status_t st = SIL_OK;
    if (sil_pil_open(&s->pil, s->rc->pil, &want, limit, &s->port, &config, err, err_len) != 0 ||
        sil_pil_settings(&s->pil, &s->settings_start, err, err_len) != 0) {
        st = config ? SIL_ERR_CONFIG : SIL_ERR_IO;
    }
    if (st == SIL_OK) {
        s->on_pil = true;
        memset(&s->status, 0, sizeof(s->status));   /* the MCU's first snapshot comes with tick 0 */
        s->status.state = EPAC_STATE_SWITCH_ON_DISABLED;
        s->status.store_boot.result = (epac_store_result_t)s->pil.ready[2];
        st = write_header(trace, err, err_len);
    }
    if (st != SIL_OK) {
        sil_pil_close(&s->pil);
        s->on_pil = false;
        sil_port_bind(NULL);
        if (s->bus != NULL) {
            sil_bus_close(s->bus);
            s->bus = NULL;
        }
    }
    return st;
}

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
    sil_port_init(&s->port, &s->world);
    s->port.store_path = rc->param_store_path;
    if (rc->pil != NULL && rc->bus_spec == NULL) {
        snprintf(err, err_len, "--pil needs a bus (the MCU takes CAN frames; --bus none "
                 "calls the drive's API in this process)");
        return SIL_ERR_CONFIG;
    }
    if (rc->bus_spec != NULL) {
        if (sil_bus_open(&s->bus, rc->bus_spec, rc->bus_log_path, err, err_len) != 0) {
            return SIL_ERR_IO;
        }
        s->port.bus = s->bus;
        s->port.bus_ep = sil_bus_attach(s->bus);
        sil_bus_set_clock(s->bus, 0.0);
    }
    sil_port_bind(&s->port);
    /* the world's sensor and amplifier are the board the drive is set up
     * for (enc_res = the sensor's resolution) */
    s->dcfg = rc->drive;
    sil_port_map_board(&rc->world, &s->dcfg.board);
    s->port.board = s->dcfg.board;

    /* the firmware's period is the float nearest to the SIL's exact one */
    epac_config_f32_t fw = rc->fw;
    fw.dt_s = (float)s->dt_s;
    if (rc->pil != NULL) {
        return open_pil(s, &fw, trace, err, err_len);
    }
    epac_param_id_t bad = EPAC_PARAM_NONE;
    epac_status_t st = epac_hal_init();
    if (st == EPAC_OK) {
        st = epac_node_init(&s->node, &fw, &s->dcfg, &bad);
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
    epac_drive_settings(&s->node.drive, &s->settings_start);
    epac_node_status(&s->node, &s->status);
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
        s->port.tick_overruns++;   /* the port reports the periods the firmware missed */
        const sil_status_t st = check_finite(s, t, err, err_len);
        if (st != SIL_OK) {
            return st;
        }
    }
    return SIL_OK;
}

/* One trace row (sil_trace_header's columns) for time t_s: the set-point,
 * the world's true state, the force and the drive's estimates, then the
 * plant's position.  The same doubles go to trace.csv and to the in-memory
 * sink (rc->trace_sink). */
static void trace_values(double row[SIL_TRACE_COLUMNS], double t_s, double vd, double vd_dot,
                         const sil_world_t *world, const epac_drive_status_t *st)
{
    const sil_plant_state_t *ps = sil_world_state(world);
    row[0] = t_s;
    row[1] = vd;
    row[2] = vd_dot;
    row[3] = ps->v_m_per_s;
    row[4] = (double)st->u_n;
    row[5] = ps->z_m;
    row[6] = (double)st->zhat_m;
    row[7] = (double)st->vhat_m_per_s;
    row[8] = sil_alpha(&world->cfg.plant, ps->z_m, ps->v_m_per_s);
    row[9] = (double)st->alpha_hat;
    row[10] = ps->x_m;
}

/* The row as one trace.csv line. */
static int trace_row(FILE *trace, const double r[SIL_TRACE_COLUMNS])
{
    return (fprintf(trace, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", r[0],
                    r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], r[9], r[10]) < 0)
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
    if (s->on_pil) {
        epac_status_t tick_st = EPAC_OK;   /* faults are in its status */
        if (sil_pil_tick(&s->pil, &s->port, s->bus, s->port.bus_ep, &tick_st, &s->status, err,
                         err_len) != 0) {
            return SIL_ERR_IO;
        }
    } else {
        (void)epac_node_tick(&s->node);   /* faults are in its status */
    }
    if (s->bus != NULL) {
        (void)sil_bus_pump(s->bus, 0);
    }
    if (!s->on_pil) {
        epac_node_status(&s->node, &s->status);
    }
    const epac_drive_status_t *st = &s->status;
    if ((double)st->u_n != s->port.u_cmd_n) {
        s->report_mismatch++;   /* what the drive reports must be what it does */
    }
    if (st->model_bad) {
        s->model_bad_ticks++;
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
    const sil_trace_sink_t sink = s->rc->trace_sink;
    if ((s->trace != NULL || sink != NULL) && s->ticks % s->rc->decimate == 0u) {
        double row[SIL_TRACE_COLUMNS];
        trace_values(row, t, vd, vd_dot, &s->world, st);
        if ((s->trace != NULL && trace_row(s->trace, row) != 0) ||
            (sink != NULL && sink(s->rc->trace_sink_ctx, row) != 0)) {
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
    if (s->on_pil) {
        char err[160];
        if (sil_pil_settings(&s->pil, &res->settings_end, err, sizeof(err)) != 0) {
            res->settings_end = s->settings_start;   /* the link failed: what is known */
        }
        res->pil = true;
        res->pil_resends = s->pil.resends;
        res->pil_bridge_drops = s->pil.bridge_drops;
        res->pil_exec_instr_max = s->pil.exec_instr_max;
        res->pil_exec_instr_mean =
            (s->pil.ticks > 0u) ? (double)s->pil.exec_instr_sum / (double)s->pil.ticks : 0.0;
        res->pil_mcu_clock = s->pil.hello[2];
        sil_pil_close(&s->pil);
        s->on_pil = false;
    } else {
        epac_drive_settings(&s->node.drive, &res->settings_end);
    }
    res->ticks = s->ticks;
    res->trace_rows = s->trace_rows;
    res->report_mismatch = s->report_mismatch;
    res->model_bad_ticks = s->model_bad_ticks;
    res->first_fault_t_s = s->first_fault_t_s;
    res->x_final_m = sil_world_state(&s->world)->x_m;
    res->end_stop_hits = sil_world_plant(&s->world)->end_stop_hits;
    res->first_end_stop_t_s = sil_world_plant(&s->world)->first_hit_t_s;
    res->store_writes = s->port.store_writes;
    if (s->bus != NULL) {
        (void)sil_bus_pump(s->bus, 0);
        sil_bus_stats(s->bus, &res->bus);
        res->n_clients = 0;
        for (size_t i = 0; i < sil_bus_client_count(s->bus) && i < SIL_BUS_CLIENT_RECORDS; i++) {
            if (sil_bus_client_stats(s->bus, i, &res->clients[res->n_clients]) == 0) {
                res->n_clients++;
            }
        }
        sil_bus_close(s->bus);
        s->bus = NULL;
    }
    sil_port_bind(NULL);
}
