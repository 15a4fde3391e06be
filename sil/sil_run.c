/*
 * sil_run.c - the batch SIL run (see sil_run.h): the scenario's set-points go
 * to the drive (over the bus through the in-process master, or straight to
 * its API), then the session step (sil_session.c) runs the control period.
 * The trace's v, z and alpha are the plant's truth; the firmware only ever
 * sees the sensor.
 */
#include <math.h>
#include <string.h>
#include "sil_master.h"
#include "sil_params.h"
#include "sil_plant.h"
#include "sil_run.h"
#include "sil_session.h"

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

void sil_run_config_paper(sil_run_config_t *rc)
{
    rc->fw.force_max_n = 0.0f;      /* the paper's force is unbounded */
    rc->fw.v_max_m_per_s = 0.0f;    /* and so is its velocity */
    rc->drive.a_max_m_per_s2 = 0.0f;  /* its set-points are used as they are */
    rc->drive.stop_cat = EPAC_STOP_CAT0;  /* with no deceleration to stop within */
}

/* Each constraint's relation to its bound and its name (epac_constraint_t);
 * NULL: no bound to state. */
static const char *const constraint_rel[EPAC_CONSTRAINT_COUNT] = {
    [EPAC_CONSTRAINT_MIN] = ">=", [EPAC_CONSTRAINT_MAX] = "<=",
    [EPAC_CONSTRAINT_FS_GE_FC] = ">=", [EPAC_CONSTRAINT_OBSERVER_L1] = ">",
    [EPAC_CONSTRAINT_OBSERVER_L2] = "<", [EPAC_CONSTRAINT_VELOCITY_LOOP] = "<=",
    [EPAC_CONSTRAINT_OBSERVER_STEP] = "<=", [EPAC_CONSTRAINT_ADAPT_LOOP] = "<",
    [EPAC_CONSTRAINT_ROBUST_PREDICTOR] = "<=", [EPAC_CONSTRAINT_PI_LOOP] = "<",
    [EPAC_CONSTRAINT_TELEMETRY_RATE] = "<=",
};
static const char *const constraint_name[EPAC_CONSTRAINT_COUNT] = {
    [EPAC_CONSTRAINT_MIN] = "its range", [EPAC_CONSTRAINT_MAX] = "its range",
    [EPAC_CONSTRAINT_FS_GE_FC] = "f_M >= f_m",
    [EPAC_CONSTRAINT_OBSERVER_L1] = "A - Lc Hurwitz",
    [EPAC_CONSTRAINT_OBSERVER_L2] = "A - Lc Hurwitz",
    [EPAC_CONSTRAINT_VELOCITY_LOOP] = "the sampled velocity loop k dt <= 1",
    [EPAC_CONSTRAINT_OBSERVER_STEP] = "the observer's accuracy dt |M(q)| <= 2",
    [EPAC_CONSTRAINT_ADAPT_LOOP] = "the sampled adaptation loop N_a < 1",
    [EPAC_CONSTRAINT_ROBUST_PREDICTOR] = "the robust predictor rob_lo dt <= 1",
    [EPAC_CONSTRAINT_PI_LOOP] = "the sampled PI loop ki dt^2 < 4 - 2 k dt",
    [EPAC_CONSTRAINT_TELEMETRY_RATE] = "one sample per control period",
};

void sil_param_fault_text(epac_status_t st, const epac_param_fault_t *f, char *err,
                          size_t err_len)
{
    const epac_param_info_t *info = epac_param_info(f->param);
    const int n = snprintf(err, err_len, "invalid firmware parameter '%s': %s",
                           info ? info->name : "?", epac_status_str(st));
    const unsigned c = (unsigned)f->constraint;
    if (n > 0 && (size_t)n < err_len && info != NULL && c < (unsigned)EPAC_CONSTRAINT_COUNT &&
        constraint_rel[c] != NULL) {
        (void)snprintf(err + n, err_len - (size_t)n, " (%s %s %.7g %s: %s)", info->name,
                       constraint_rel[c], (double)f->bound, info->unit, constraint_name[c]);
    }
}

sil_status_t sil_run_check(const sil_run_config_t *rc, char *err, size_t err_len)
{
    if (!(rc->duration_s > 0.0) || !isfinite(rc->duration_s) || rc->decimate < 1u ||
        !(rc->rate_hz > 0.0) || !isfinite(rc->rate_hz) ||
        !(rc->master_rate_hz >= 0.0) || !isfinite(rc->master_rate_hz)) {
        snprintf(err, err_len, "duration, rate and master rate must be > 0 and decimate >= 1");
        return SIL_ERR_CONFIG;
    }
    /* the drive's own validation, with the period the run will give it */
    epac_settings_t s = {.comp = rc->fw, .drive = rc->drive};
    s.comp.dt_s = (float)(1.0 / rc->rate_hz);
    epac_param_fault_t fault;
    const epac_status_t st = epac_settings_check(&s, &fault);
    if (st != EPAC_OK) {
        sil_param_fault_text(st, &fault, err, err_len);
        return SIL_ERR_CONFIG;
    }
    const char *field = NULL;
    if (sil_world_config_validate(&rc->world, &field) != 0) {
        /* the --set name, its value and what it may be, where it has one */
        const sil_param_t *sp = sil_param_by_field("", field);
        if (sp != NULL) {
            snprintf(err, err_len,
                     "invalid plant/sensor/actuator parameter '%s': %s = %g [%s] (%s)", field,
                     sp->name, sil_param_get(rc, sp), sp->unit, sp->doc);
        } else {
            snprintf(err, err_len, "invalid plant/sensor/actuator parameter '%s'",
                     field ? field : "?");
        }
        return SIL_ERR_CONFIG;
    }
    const double h_lambda = sil_plant_stiffness_per_s(&rc->world.plant) /
                            (rc->rate_hz * (double)rc->world.substeps);
    if (!(h_lambda <= SIL_RK4_STEP_LIMIT)) {
        snprintf(err, err_len, "invalid plant parameters: too stiff for the RK4 step "
                 "(h |lambda| = %.3g > %.2g; check plant.m, plant.sigma0, plant.sigma1, "
                 "plant.ripple / plant.ripple_period, or raise --substeps)", h_lambda,
                 SIL_RK4_STEP_LIMIT);
        return SIL_ERR_CONFIG;
    }
    sil_metrics_t m;
    if (sil_metrics_init(&m, &rc->metrics, &field) != 0) {
        snprintf(err, err_len, "invalid metrics parameter '%s'", field ? field : "?");
        return SIL_ERR_CONFIG;
    }
    return SIL_OK;
}

/* The outcome of a run that ran: a fault, a non-finite state or an end-stop
 * hit is not ok (the first that applies gives the reason). */
static sil_status_t outcome(const sil_session_t *s, sil_status_t step, const char *step_err,
                            sil_run_result_t *res)
{
    if (step == SIL_ERR_FAULT) {
        snprintf(res->reason, sizeof(res->reason), "%s", step_err);
        return SIL_ERR_FAULT;
    }
    if (!isnan(s->first_fault_t_s)) {
        snprintf(res->reason, sizeof(res->reason), "the drive went to %s (%s) at t = %.6g s",
                 epac_drive_state_str(res->drive.state), epac_drive_fault_str(res->drive.fault),
                 s->first_fault_t_s);
        return SIL_ERR_FAULT;
    }
    if (res->end_stop_hits > 0u) {
        snprintf(res->reason, sizeof(res->reason),
                 "end stop hit: %llu hit(s) of the plant's stops (plant.travel = %g m), "
                 "the first at t = %.6g s", (unsigned long long)res->end_stop_hits,
                 s->rc->world.plant.travel_m, res->first_end_stop_t_s);
        return SIL_ERR_FAULT;
    }
    return SIL_OK;
}

sil_status_t sil_run(const sil_run_config_t *rc, const sil_scenario_t *sc, FILE *trace,
                     sil_run_result_t *res, char *err, size_t err_len)
{
    memset(res, 0, sizeof(*res));
    res->first_fault_t_s = NAN;
    res->first_end_stop_t_s = NAN;
    sil_session_t s;
    sil_status_t st = sil_session_open(&s, rc, trace, err, err_len);
    if (st != SIL_OK) {
        res->status = st;
        return st;
    }
    const double mrate = (rc->master_rate_hz > 0.0) ? rc->master_rate_hz : rc->rate_hz;
    sil_master_t master;
    memset(&master, 0, sizeof(master));
    if (s.bus != NULL) {
        if (sil_master_init(&master, s.bus, rc->drive.node_id, mrate) != 0) {
            snprintf(err, err_len, "no free endpoint on bus %s", rc->bus_spec);
            sil_session_close(&s, res);
            res->status = SIL_ERR_IO;
            return SIL_ERR_IO;
        }
        (void)sil_master_enable(&master);
    } else {
        (void)epac_drive_command(&s.node.drive, EPAC_DRIVE_CMD_ENABLE);
    }

    const uint64_t n_ticks = (uint64_t)llround(rc->duration_s * rc->rate_hz);
    const double direct_period_s = 1.0 / mrate;
    double direct_next_s = 0.0;
    char step_err[160] = "";
    /* a force scenario's values are forces (SetForce); the trace and the
     * metrics then take the set-point the drive used */
    const bool by_force = sil_scenario_is_force(sc) != 0;
    for (uint64_t n = 0; n < n_ticks && st == SIL_OK; n++) {
        const double t = sil_session_time_s(&s);
        double vd = 0.0;
        double vd_dot = 0.0;
        sil_scenario_eval(sc, t, &vd, &vd_dot);
        if (s.bus != NULL) {
            sil_bus_set_clock(s.bus, t);
            if (by_force) {
                sil_master_step_force(&master, t, vd, 0.0);   /* SetForce onto the bus, at once */
            } else {
                sil_master_step(&master, t, vd, vd_dot);   /* SetVelocity onto the bus */
            }
        } else if (t + 1e-9 >= direct_next_s) {       /* the master's schedule, no bus */
            if (by_force) {
                (void)epac_drive_set_force(&s.node.drive, (float)vd, 0.0f);
            } else {
                (void)epac_drive_set_velocity(&s.node.drive, (float)vd, (float)vd_dot);
            }
            direct_next_s += direct_period_s;
        }
        if (by_force) {
            vd = NAN;
            vd_dot = NAN;
        }
        st = sil_session_step(&s, vd, vd_dot, sil_scenario_time_since_edge(sc, t), step_err,
                              sizeof(step_err));
    }
    if (s.bus != NULL) {
        sil_master_drain(&master);   /* the drive's last frames */
        res->master_sent = master.sent;
        res->master_received = master.received;
    }
    sil_session_close(&s, res);
    if (st == SIL_ERR_IO) {
        snprintf(err, err_len, "%s", step_err);
        res->status = st;
        return st;
    }
    res->status = outcome(&s, st, step_err, res);
    if (res->status != SIL_OK) {
        snprintf(err, err_len, "%s", res->reason);
    }
    return res->status;
}
