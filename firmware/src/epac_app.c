/*
 * epac_app.c - the control tick: HAL in, compensator, HAL out.
 */
#include <math.h>
#include <stddef.h>
#include "epac/epac_config.h"
#include "epac/epac_app.h"
#include "epac/epac_mathf.h"
#include "epac_hal.h"

/* The first-order hold extends v_d for at most this long after a set-point
 * (the default watchdog period); after it v_d holds. */
#define SETPOINT_HOLD_MAX_S 0.1f

bool epac_app_port_limit_usable(float limit_n)
{
    const epac_param_info_t *info = epac_param_info(EPAC_PARAM_FORCE_MAX);
    return limit_n == INFINITY || (limit_n > 0.0f && epac_param_in_range(info, limit_n));
}

epac_status_t epac_app_init(epac_app_t *app, const epac_config_f32_t *cfg,
                            epac_param_id_t *bad_param)
{
    EPAC_ASSERT(app != NULL && cfg != NULL);
    /* all or nothing: every check comes before the first store into app, so
     * a refused config leaves the application as it was */
    const float hal_max = epac_hal_motor_force_limit_n();
    if (!epac_app_port_limit_usable(hal_max)) {
        if (bad_param != NULL) {
            *bad_param = EPAC_PARAM_FORCE_MAX;
        }
        return EPAC_ERR_PORT;
    }
    /* the merged config below validates whenever cfg does: force_max and
     * rob_vel_avg enter validation only through their own ranges, and the
     * merge picks values inside them */
    const epac_status_t st = epac_config_validate_f32(cfg, bad_param);
    if (st != EPAC_OK) {
        return st;
    }
    app->cfg = *cfg;
    app->vd_m_per_s = 0.0f;
    app->vd_dot_m_per_s2 = 0.0f;
    app->setpoint_age = 0u;
    app->vd_used_m_per_s = 0.0f;
    app->enabled = false;
    app->v_meas_m_per_s = 0.0f;
    app->u_n = 0.0f;
    app->counters = (epac_app_counters_t){0};
    /* the actuator's own limit wins when it is the tighter one */
    if (hal_max < INFINITY && (app->cfg.force_max_n == 0.0f || hal_max < app->cfg.force_max_n)) {
        app->cfg.force_max_n = hal_max;
    }
    /* rob_vel_avg 2 (auto): the kind of velocity the port's encoder gives */
    if (app->cfg.robust.vel_avg == EPAC_ROB_VEL_AVG_AUTO) {
        app->cfg.robust.vel_avg = epac_hal_encoder_velocity_is_mean() ? 1.0f : 0.0f;
    }
    app->last_status = epac_compensator_init_f32(&app->comp, &app->cfg, bad_param);
    return app->last_status;
}

epac_status_t epac_app_set_setpoint(epac_app_t *app, float vd_m_per_s,
                                    float vd_dot_m_per_s2)
{
    EPAC_ASSERT(app != NULL);
    if (!isfinite(vd_m_per_s) || !isfinite(vd_dot_m_per_s2)) {
        return EPAC_ERR_NOT_FINITE;
    }
    if (app->cfg.v_max_m_per_s > 0.0f && fabsf(vd_m_per_s) > app->cfg.v_max_m_per_s) {
        return EPAC_ERR_RANGE;
    }
    app->vd_m_per_s = vd_m_per_s;
    app->vd_dot_m_per_s2 = vd_dot_m_per_s2;
    app->setpoint_age = 0u;
    return EPAC_OK;
}

void epac_app_enable(epac_app_t *app, bool enable)
{
    EPAC_ASSERT(app != NULL);
    if (enable && !app->enabled) {
        epac_compensator_reset_f32(&app->comp);
    }
    app->enabled = enable;
    if (!enable) {
        app->u_n = 0.0f;
        (void)epac_hal_motor_force(0.0f);
    }
}

epac_status_t epac_app_tick(epac_app_t *app)
{
    EPAC_ASSERT(app != NULL);
    const uint32_t t0 = epac_hal_time_us();
    app->counters.ticks++;

    float v = 0.0f;
    epac_status_t st = epac_hal_encoder_velocity(&v);
    if (st == EPAC_OK && !isfinite(v)) {
        st = EPAC_ERR_SENSOR;
    }
    /* first-order hold of the set-point between updates, for at most
     * SETPOINT_HOLD_MAX_S */
    const float age_s = epac_fminf((float)app->setpoint_age * app->cfg.dt_s, SETPOINT_HOLD_MAX_S);
    const float vd = app->vd_m_per_s + app->vd_dot_m_per_s2 * age_s;
    app->vd_used_m_per_s = isfinite(vd) ? vd : app->vd_m_per_s;
    if (app->setpoint_age < UINT32_MAX) {
        app->setpoint_age++;
    }
    float force = 0.0f;
    if (st != EPAC_OK) {
        app->counters.sensor_faults++;
        st = EPAC_ERR_SENSOR;
    } else {
        app->v_meas_m_per_s = v;
        if (app->enabled && app->cfg.v_max_m_per_s > 0.0f &&
            fabsf(v) > EPAC_OVERSPEED_FACTOR * app->cfg.v_max_m_per_s) {
            app->counters.overspeed++;
            st = EPAC_ERR_OVERSPEED;
            epac_compensator_skip_f32(&app->comp);   /* 0 N over this period */
        } else if (app->enabled) {
            const epac_comp_in_f32_t in = {
                .v_m_per_s = v,
                .vd_m_per_s = app->vd_used_m_per_s,
                .vd_dot_m_per_s2 = app->vd_dot_m_per_s2,
                .dt_s = app->cfg.dt_s,
            };
            st = epac_compensator_step_f32(&app->comp, &in, NULL);   /* out: app->comp.out */
            if (st == EPAC_OK) {
                force = app->comp.out.u_n;
            } else {
                app->counters.comp_faults++;
            }
        }
    }
    if (st == EPAC_ERR_SENSOR && app->enabled) {
        epac_compensator_skip_f32(&app->comp);   /* 0 N over this period */
    }
    app->u_n = force;
    if (epac_hal_motor_force(force) != EPAC_OK) {
        app->counters.actuator_faults++;
        if (st == EPAC_OK) {
            st = EPAC_ERR_ACTUATOR;
        }
    }
    const uint32_t exec_us = epac_hal_time_us() - t0;
    if (exec_us > app->counters.exec_us_max) {
        app->counters.exec_us_max = exec_us;
    }
    app->last_status = st;
    return st;
}
