/*
 * sil_run.c - the SIL main loop (see sil_run.h).
 *
 * Per tick n at t = n dt:  v_d(t) from the scenario -> the firmware's control
 * tick (HAL: sensor read, compensator, force command) -> metrics and trace on
 * the plant's true state at t -> the world advances one period with that force
 * held.  The trace's v, z and alpha are the plant's truth; the firmware only
 * ever sees the sensor.
 */
#include <math.h>
#include <string.h>
#include "epac_hal.h"
#include "sil_master.h"
#include "sil_plant.h"
#include "sil_port.h"
#include "sil_run.h"

const char sil_trace_header[] = "t,vd,vd_dot,v,u,z,zhat,vhat,alpha,ahat";

int sil_run_prepare(const sil_run_config_t *rc, epac_config_f32_t *fw, sil_world_t *world,
                    sil_metrics_t *metrics, char *err, size_t err_len)
{
    /* the firmware's period is the float nearest to the SIL's exact one */
    *fw = rc->fw;
    fw->dt_s = (float)(1.0 / rc->rate_hz);
    const char *bad = NULL;
    if (sil_world_init(world, &rc->world, &bad) != 0) {
        snprintf(err, err_len, "invalid world parameter '%s'", bad ? bad : "?");
        return -1;
    }
    if (sil_metrics_init(metrics, &rc->metrics, &bad) != 0) {
        snprintf(err, err_len, "invalid metrics parameter '%s'", bad ? bad : "?");
        return -1;
    }
    return 0;
}

int sil_trace_row(FILE *trace, double t_s, double vd, double vd_dot, const sil_world_t *world,
                  double u_n, const epac_comp_out_f32_t *out)
{
    const sil_plant_state_t *ps = sil_world_state(world);
    const double alpha = sil_alpha(&world->cfg.plant, ps->z_m, ps->v_m_per_s);
    return (fprintf(trace, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", t_s, vd,
                    vd_dot, ps->v_m_per_s, u_n, ps->z_m, (double)out->zhat_m,
                    (double)out->vhat_m_per_s, alpha, (double)out->alpha_hat) < 0)
               ? -1
               : 0;
}

void sil_run_config_default(sil_run_config_t *rc)
{
    memset(rc, 0, sizeof(*rc));
    epac_config_default_f32(&rc->fw);
    sil_world_config_default(&rc->world);
    sil_metrics_config_default(&rc->metrics);
    rc->rate_hz = 1000.0;
    rc->duration_s = 10.0;
    rc->decimate = 1u;
    epac_drive_config_default(&rc->drive);
    rc->bus_spec = "inproc";
    rc->bus_log_path = NULL;
    rc->master_rate_hz = 0.0;
}

int sil_run(const sil_run_config_t *rc, const sil_scenario_t *sc, FILE *trace,
            sil_run_result_t *res, char *err, size_t err_len)
{
    memset(res, 0, sizeof(*res));
    if (!(rc->duration_s > 0.0) || !isfinite(rc->duration_s) || rc->decimate < 1u ||
        !(rc->rate_hz > 0.0) || !isfinite(rc->rate_hz)) {
        snprintf(err, err_len, "duration and rate must be > 0 and decimate >= 1");
        return -1;
    }
    const double dt = 1.0 / rc->rate_hz;
    epac_config_f32_t fw;
    sil_world_t world;
    sil_metrics_t metrics;
    if (sil_run_prepare(rc, &fw, &world, &metrics, err, err_len) != 0) {
        return -1;
    }
    sil_port_t port = {.world = &world};
    sil_bus_t *bus = NULL;
    sil_master_t master;
    memset(&master, 0, sizeof(master));
    if (rc->bus_spec != NULL) {
        if (sil_bus_open(&bus, rc->bus_spec, rc->bus_log_path, err, err_len) != 0) {
            return -1;
        }
        port.bus = bus;
        port.bus_ep = sil_bus_attach(bus);
        const double mrate = (rc->master_rate_hz > 0.0) ? rc->master_rate_hz : rc->rate_hz;
        if (port.bus_ep < 0 || sil_master_init(&master, bus, rc->drive.node_id, mrate) != 0) {
            snprintf(err, err_len, "no free endpoint on bus %s", rc->bus_spec);
            sil_bus_close(bus);
            return -1;
        }
        sil_bus_set_clock(bus, 0.0);
    }
    sil_port_bind(&port);

    /* the drive (bus runs) or the bare application (no bus) */
    epac_drive_t drive;
    epac_app_t app_direct;
    epac_app_t *app = (bus != NULL) ? &drive.app : &app_direct;
    epac_param_id_t bad_param = EPAC_PARAM_NONE;
    epac_status_t st = (bus != NULL) ? epac_drive_init(&drive, &fw, &rc->drive, &bad_param)
                                     : epac_app_init(&app_direct, &fw, &bad_param);
    if (st == EPAC_OK) {
        st = epac_hal_init();
    }
    if (st != EPAC_OK) {
        const epac_param_info_t *info = epac_param_info(bad_param);
        snprintf(err, err_len, "invalid firmware parameter '%s': %s",
                 info ? info->name : "drive setting", epac_status_str(st));
        sil_port_bind(NULL);
        if (bus != NULL) {
            sil_bus_close(bus);
        }
        return -1;
    }
    if (bus != NULL) {
        (void)sil_master_enable(&master);
    } else {
        epac_app_enable(&app_direct, true);
    }

    const uint64_t n_ticks = (uint64_t)llround(rc->duration_s / dt);
    if (trace != NULL) {
        fprintf(trace, "%s\n", sil_trace_header);
    }
    int rc_out = 0;
    for (uint64_t n = 0; n < n_ticks; n++) {
        const double t = (double)n * dt;
        double vd = 0.0;
        double vd_dot = 0.0;
        sil_scenario_eval(sc, t, &vd, &vd_dot);
        if (bus != NULL) {
            sil_bus_set_clock(bus, t);
            sil_master_step(&master, t, vd, vd_dot);  /* SetVelocity onto the bus */
            (void)sil_bus_pump(bus, 0);
            (void)epac_drive_tick(&drive);          /* faults are in its counters */
            (void)sil_bus_pump(bus, 0);
        } else {
            (void)epac_app_set_setpoint(&app_direct, (float)vd, (float)vd_dot);
            (void)epac_app_tick(&app_direct);       /* faults are in app.counters */
        }

        const sil_plant_state_t *ps = sil_world_state(&world);
        const epac_comp_out_f32_t *out = &app->comp.out;
        const double u = port.u_cmd_n;
        const sil_metrics_sample_t ms = {
            .t_s = t,
            .v_m_per_s = ps->v_m_per_s,
            .vd_m_per_s = vd,
            .z_m = ps->z_m,
            .zhat_m = (double)out->zhat_m,
            .alpha_hat = (double)out->alpha_hat,
            .u_n = u,
            .time_since_edge_s = sil_scenario_time_since_edge(sc, t),
        };
        (void)sil_metrics_add(&metrics, &ms);
        if (trace != NULL && n % rc->decimate == 0u) {
            if (sil_trace_row(trace, t, vd, vd_dot, &world, u, out) != 0) {
                snprintf(err, err_len, "cannot write the trace");
                rc_out = -1;
                break;
            }
            res->trace_rows++;
        }
        if (sil_world_advance(&world, u, dt) != 0) {
            snprintf(err, err_len, "world refused the force %g N at t = %g s", u, t);
            rc_out = -1;
            break;
        }
        sil_port_advance_clock(&port, dt);
        res->ticks++;
    }
    if (bus != NULL) {
        sil_master_drain(&master);   /* the drive's last frames */
        res->drive = drive.counters;
        res->final_state = drive.state;
        res->final_fault = drive.fault;
        res->master_sent = master.sent;
        res->master_received = master.received;
        sil_bus_stats(bus, &res->bus);
        sil_bus_close(bus);
    }
    (void)sil_metrics_result(&metrics, &res->metrics);
    res->app = app->counters;
    res->comp = app->comp.counters;
    res->adapt_frozen = app->comp.adapt.frozen_count;
    res->x_final_m = sil_world_state(&world)->x_m;
    sil_port_bind(NULL);
    return rc_out;
}
