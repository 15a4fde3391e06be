/*
 * sil_world.c - actuator, plant and sensor tied into one control period.
 */
#include "sil_world.h"

#include <math.h>
#include <stddef.h>

void sil_world_config_default(sil_world_config_t *cfg)
{
    if (cfg == NULL) {
        return;
    }
    sil_plant_params_default(&cfg->plant);
    sil_actuator_config_default(&cfg->actuator);
    sil_sensor_config_default(&cfg->sensor);
    cfg->substeps = SIL_WORLD_SUBSTEPS_DEFAULT;
}

int sil_world_config_validate(const sil_world_config_t *cfg, const char **bad_field)
{
    if (cfg == NULL) {
        if (bad_field != NULL) {
            *bad_field = "cfg";
        }
        return -1;
    }
    if (sil_plant_params_validate(&cfg->plant, bad_field) != 0 ||
        sil_actuator_config_validate(&cfg->actuator, bad_field) != 0 ||
        sil_sensor_config_validate(&cfg->sensor, bad_field) != 0) {
        return -1;
    }
    if (cfg->substeps < 1u) {
        if (bad_field != NULL) {
            *bad_field = "substeps";
        }
        return -1;
    }
    if (bad_field != NULL) {
        *bad_field = NULL;
    }
    return 0;
}

int sil_world_init(sil_world_t *w, const sil_world_config_t *cfg, const char **bad_field)
{
    if (w == NULL) {
        if (bad_field != NULL) {
            *bad_field = "w";
        }
        return -1;
    }
    if (sil_world_config_validate(cfg, bad_field) != 0) {
        return -1;
    }
    w->cfg = *cfg;
    if (sil_plant_init(&w->plant, &cfg->plant) != 0 ||
        sil_actuator_init(&w->act, &cfg->actuator, bad_field) != 0 ||
        sil_sensor_init(&w->sensor, &cfg->sensor, 0.0, 0.0, bad_field) != 0) {
        return -1; /* unreachable after validation; kept as a guard */
    }
    w->applied_force_n = 0.0;
    w->t_last_read_s = 0.0;
    w->v_meas_m_per_s = 0.0;
    w->read_fresh = false;
    return 0;
}

int sil_world_reset(sil_world_t *w, const sil_plant_state_t *s0)
{
    if (w == NULL || s0 == NULL) {
        return -1;
    }
    sil_sensor_t sensor = w->sensor;
    if (!isfinite(s0->x_m) || !isfinite(s0->v_m_per_s) || !isfinite(s0->z_m) ||
        !isfinite(s0->work_j) ||
        sil_sensor_reset(&sensor, s0->x_m, s0->v_m_per_s) != 0) {
        return -1;
    }
    (void)sil_plant_start(&w->plant, s0);  /* cannot fail: checked above */
    (void)sil_actuator_reset(&w->act, 0.0);
    w->sensor = sensor;
    w->applied_force_n = 0.0;
    w->t_last_read_s = 0.0;
    w->v_meas_m_per_s = 0.0;
    w->read_fresh = false;
    return 0;
}

int sil_world_advance(sil_world_t *w, double u_cmd_n, double dt_s)
{
    if (w == NULL || !isfinite(u_cmd_n) || !isfinite(dt_s) || dt_s <= 0.0) {
        return -1;
    }
    const double h_s = dt_s / (double)w->cfg.substeps;
    if (!(h_s > 0.0)) {
        return -1; /* dt_s so small that the substep underflows */
    }
    if (w->act.cfg.tau_s <= 0.0) {
        /* no lag: the actuator gives the same (limited) force in every
         * substep, so the plant takes them all with that one force */
        const double f = sil_actuator_apply(&w->act, u_cmd_n, h_s);
        (void)sil_plant_rk4_steps(&w->plant, f, h_s, w->cfg.substeps);
        w->applied_force_n = f;
    } else {
        for (unsigned i = 0; i < w->cfg.substeps; i++) {
            const double f = sil_actuator_apply(&w->act, u_cmd_n, h_s);
            /* f is finite: u_cmd_n and h_s were checked */
            (void)sil_plant_rk4_step(&w->plant, f, h_s);
            w->applied_force_n = f;
        }
    }
    w->read_fresh = false;
    return 0;
}

double sil_world_measure(sil_world_t *w)
{
    if (w == NULL) {
        return (double)NAN;
    }
    if (w->read_fresh) {
        return w->v_meas_m_per_s;
    }
    const double t = w->plant.t_s;
    double v = (double)NAN;
    if (sil_sensor_read(&w->sensor, w->plant.s.x_m, w->plant.s.v_m_per_s,
                        t - w->t_last_read_s, &v) != 0) {
        v = (double)NAN;
    }
    w->t_last_read_s = t;
    w->v_meas_m_per_s = v;
    w->read_fresh = true;
    return v;
}

double sil_world_applied_force_n(const sil_world_t *w)
{
    return w->applied_force_n;
}

double sil_world_time_s(const sil_world_t *w)
{
    return w->plant.t_s;
}

const sil_plant_state_t *sil_world_state(const sil_world_t *w)
{
    return &w->plant.s;
}

const sil_plant_t *sil_world_plant(const sil_world_t *w)
{
    return &w->plant;
}
