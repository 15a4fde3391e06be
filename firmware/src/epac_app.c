/*
 * epac_app.c - the control tick: HAL in, position and travel, set-point in
 * use, compensator, HAL out (see epac_app.h).
 */
#include <math.h>
#include <stddef.h>
#include "epac/epac_config.h"
#include "epac/epac_app.h"
#include "epac/epac_defaults.h"
#include "epac/epac_mathf.h"
#include "epac/epac_hal.h"

/* Encoder counts of margin a travel limit keeps besides the loop's lag. */
#define TRAVEL_MARGIN_COUNTS 10.0f

bool epac_app_port_limit_usable(float limit_n)
{
    const epac_param_info_t *info = epac_param_info(EPAC_PARAM_FORCE_MAX);
    return limit_n == INFINITY || (limit_n > 0.0f && epac_param_in_range(info, limit_n));
}

/* What init and rebuild both check before they touch app: a port limit the
 * application can use, and the config.  The merged config of build()
 * validates whenever cfg does: force_max and rob_vel_avg enter validation
 * only through their own ranges, and the merge picks values inside them. */
static epac_status_t check_config(const epac_config_f32_t *cfg, epac_param_id_t *bad_param)
{
    if (!epac_app_port_limit_usable(epac_hal_motor_force_limit_n())) {
        if (bad_param != NULL) {
            *bad_param = EPAC_PARAM_FORCE_MAX;
        }
        return EPAC_ERR_PORT;
    }
    return epac_config_validate_f32(cfg, bad_param);
}

/* No force set-point: f_d = 0, taken at once (every enable, disable, stop). */
static void clear_force(epac_app_t *app)
{
    app->fd_n = 0.0f;
    app->fd_rate_n_per_s = 0.0f;
}

/* Everything but the position, the measured velocity and the motion
 * settings (a_max, enc_res, travel) from a checked config. */
static epac_status_t build(epac_app_t *app, const epac_config_f32_t *cfg,
                           epac_param_id_t *bad_param)
{
    app->cfg = *cfg;
    app->vd_used_m_per_s = 0.0f;
    app->vd_dot_used_m_per_s2 = 0.0f;
    clear_force(app);
    app->fd_used_n = 0.0f;
    app->enabled = false;
    app->u_n = 0.0f;
    app->events = 0u;
    /* the counters are kept: a rebuild (a parameter write, a load) is no
     * new start, and a fault counted before it stays counted (the SIL's
     * summary and the snapshot read them after the run's last writes) */
    /* the actuator's own limit wins when it is the tighter one */
    const float hal_max = epac_hal_motor_force_limit_n();
    if (hal_max < INFINITY && (app->cfg.force_max_n == 0.0f || hal_max < app->cfg.force_max_n)) {
        app->cfg.force_max_n = hal_max;
    }
    /* rob_vel_avg 2 (auto): the kind of velocity the port's encoder gives */
    if (app->cfg.robust.vel_avg == EPAC_ROB_VEL_AVG_AUTO) {
        app->cfg.robust.vel_avg = epac_hal_encoder_velocity_is_mean() ? 1.0f : 0.0f;
    }
    const epac_setpoint_config_t spc = {
        .dt_s = app->cfg.dt_s,
        .v_max_m_per_s = app->cfg.v_max_m_per_s,
        .a_max_m_per_s2 = app->sp.cfg.a_max_m_per_s2,
    };
    epac_setpoint_init_f32(&app->sp, &spc);
    app->last_status = epac_compensator_init_f32(&app->comp, &app->cfg, bad_param);
    return app->last_status;
}

epac_status_t epac_app_init(epac_app_t *app, const epac_config_f32_t *cfg,
                            epac_param_id_t *bad_param)
{
    EPAC_ASSERT(app != NULL && cfg != NULL);
    const epac_status_t st = check_config(cfg, bad_param);
    if (st != EPAC_OK) {
        return st;   /* all or nothing: app is as it was */
    }
    app->v_meas_m_per_s = 0.0f;
    app->pos_valid = false;
    app->pos_counts = 0;
    app->count_last = 0u;
    app->enc_res_m = (float)EPAC_DEFAULT_ENC_RES;
    app->travel = (epac_app_travel_t){0};
    app->sp.cfg.a_max_m_per_s2 = 0.0f;
    app->counters = (epac_app_counters_t){0};   /* only here: a rebuild keeps them */
    return build(app, cfg, bad_param);
}

epac_status_t epac_app_rebuild(epac_app_t *app, const epac_config_f32_t *cfg,
                               epac_param_id_t *bad_param)
{
    EPAC_ASSERT(app != NULL && cfg != NULL);
    const epac_status_t st = check_config(cfg, bad_param);
    if (st != EPAC_OK) {
        return st;
    }
    return build(app, cfg, bad_param);
}

void epac_app_set_motion(epac_app_t *app, float a_max_m_per_s2, float enc_res_m,
                         const epac_app_travel_t *travel)
{
    EPAC_ASSERT(app != NULL && travel != NULL && a_max_m_per_s2 >= 0.0f && enc_res_m > 0.0f);
    EPAC_ASSERT(!travel->on || (travel->pos_min_m < travel->pos_max_m &&
                                travel->a_brake_m_per_s2 > 0.0f));
    epac_setpoint_config_t spc = app->sp.cfg;
    spc.a_max_m_per_s2 = a_max_m_per_s2;
    epac_setpoint_configure_f32(&app->sp, &spc);
    if (enc_res_m != app->enc_res_m) {
        /* another encoder scale: the counts so far mean something else */
        app->pos_valid = false;
        app->pos_counts = 0;
    }
    app->enc_res_m = enc_res_m;
    app->travel = *travel;
}

float epac_app_position_m(const epac_app_t *app)
{
    EPAC_ASSERT(app != NULL);
    return app->pos_valid ? (float)app->pos_counts * app->enc_res_m : 0.0f;
}

/* The distance an axis at velocity v needs to stop at the braking
 * deceleration, with the loop's lag (about 1/k behind the set-point, plus
 * two periods of latency) and a few counts of margin [m]. */
static float stop_distance_m(const epac_app_t *app, float v)
{
    const float av = fabsf(v);
    return av * av / (2.0f * app->travel.a_brake_m_per_s2) +
           av * (1.0f / app->cfg.gains.k_per_s + 2.0f * app->cfg.dt_s) +
           TRAVEL_MARGIN_COUNTS * app->enc_res_m;
}

/* Would an axis at position pos moving at v > 0 (< 0) end beyond pos_max
 * (pos_min) if it braked now? */
static bool leaves_travel(const epac_app_t *app, float pos, float v)
{
    if (!app->travel.on || !app->pos_valid) {
        return false;
    }
    if (v > 0.0f) {
        return pos + stop_distance_m(app, v) >= app->travel.pos_max_m;
    }
    if (v < 0.0f) {
        return pos - stop_distance_m(app, v) <= app->travel.pos_min_m;
    }
    return false;
}

/* The force f within the force limit (the merged limit: the compensator's
 * clip gives the same value). */
static float limit_force(const epac_app_t *app, float f)
{
    const float fm = app->cfg.force_max_n;
    if (fm > 0.0f) {
        return (f > fm) ? fm : ((f < -fm) ? -fm : f);
    }
    return f;
}

/* The force mode's travel check: would the axis at pos moving at v end
 * beyond a limit if force f (within the limit) drove it for
 * EPAC_APP_FORCE_LEAD_PERIODS periods and it braked then?  The force's
 * gain of velocity is counted toward the end it pushes to, its loss never
 * (no credit for friction or for a force that points the other way). */
static bool force_leaves_travel(const epac_app_t *app, float pos, float v, float f)
{
    const float dv = f / app->cfg.model.mass_kg * (EPAC_APP_FORCE_LEAD_PERIODS * app->cfg.dt_s);
    const float v_hi = (dv > 0.0f) ? v + dv : v;
    const float v_lo = (dv < 0.0f) ? v + dv : v;
    return leaves_travel(app, pos, v_hi) || leaves_travel(app, pos, v_lo);
}

epac_status_t epac_app_set_force(epac_app_t *app, float f_n, float f_rate_n_per_s)
{
    EPAC_ASSERT(app != NULL);
    if (app->cfg.mode != EPAC_MODE_FORCE) {
        return EPAC_ERR_STATE;
    }
    if (!isfinite(f_n) || !isfinite(f_rate_n_per_s)) {
        return EPAC_ERR_NOT_FINITE;
    }
    if (f_rate_n_per_s < 0.0f) {
        return EPAC_ERR_RANGE;
    }
    if (force_leaves_travel(app, epac_app_position_m(app), app->v_meas_m_per_s,
                            limit_force(app, f_n))) {
        return EPAC_ERR_RANGE;
    }
    app->fd_n = f_n;
    app->fd_rate_n_per_s = f_rate_n_per_s;
    return EPAC_OK;
}

/* The force set-point this tick: the last one's moved toward f_d by at
 * most its rate times dt (a ramp the drive runs at its own ticks), or f_d
 * itself at a rate of 0. */
static float force_in_use(const epac_app_t *app)
{
    const float rate = app->fd_rate_n_per_s;
    if (!(rate > 0.0f)) {
        return app->fd_n;
    }
    return epac_towardf(app->fd_used_n, app->fd_n, rate * app->cfg.dt_s);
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
    /* a set-point that points further out than the axis could stop inside
     * the travel from */
    if (leaves_travel(app, epac_app_position_m(app), vd_m_per_s)) {
        return EPAC_ERR_RANGE;
    }
    epac_setpoint_set_f32(&app->sp, vd_m_per_s, vd_dot_m_per_s2);
    return EPAC_OK;
}

void epac_app_enable(epac_app_t *app, bool enable)
{
    EPAC_ASSERT(app != NULL);
    if (enable && !app->enabled) {
        epac_compensator_reset_f32(&app->comp);
        epac_setpoint_start_f32(&app->sp, app->v_meas_m_per_s);
    }
    app->enabled = enable;
    clear_force(app);   /* never an old force set-point */
    if (!enable) {
        app->u_n = 0.0f;
        (void)epac_hal_motor_force(0.0f);
    }
}

void epac_app_stop(epac_app_t *app, float a_m_per_s2)
{
    EPAC_ASSERT(app != NULL && a_m_per_s2 > 0.0f);
    clear_force(app);
    epac_setpoint_stop_f32(&app->sp, app->v_meas_m_per_s, a_m_per_s2);
}

/* The encoder's count: the position extended past 32 bits (the difference
 * of two reads as a signed 32-bit number: exact while the axis moves less
 * than 2^31 counts per period). */
static epac_status_t read_position(epac_app_t *app)
{
    int32_t c = 0;
    const epac_status_t st = epac_hal_encoder_count(&c);
    if (st == EPAC_ERR_UNSUPPORTED) {
        app->pos_valid = false;
        return EPAC_OK;
    }
    if (st != EPAC_OK) {
        return EPAC_ERR_SENSOR;
    }
    const uint32_t raw = (uint32_t)c;
    if (!app->pos_valid) {
        app->pos_counts = (int64_t)c;   /* the port's count is the origin */
        app->pos_valid = true;
    } else {
        app->pos_counts += (int64_t)(int32_t)(raw - app->count_last);
    }
    app->count_last = raw;
    return EPAC_OK;
}

epac_status_t epac_app_tick(epac_app_t *app)
{
    EPAC_ASSERT(app != NULL);
    const uint32_t t0 = epac_hal_time_us();
    app->counters.ticks++;
    app->events = 0u;

    float v = 0.0f;
    epac_status_t st = epac_hal_encoder_velocity(&v);
    if (st == EPAC_OK && !isfinite(v)) {
        st = EPAC_ERR_SENSOR;
    }
    if (st == EPAC_OK) {
        st = read_position(app);
    }
    const bool force_mode = app->cfg.mode == EPAC_MODE_FORCE;
    /* the force set-point this tick (its ramp moves on every tick); at
     * |v| >= v_max none that pushes further out (the force mode's speed
     * limit, flagged as the velocity limit) */
    app->fd_used_n = (force_mode && app->enabled && !app->sp.ramp) ? force_in_use(app) : 0.0f;
    if (force_mode && !app->sp.ramp) {
        app->sp.limited = 0u;
        if (st == EPAC_OK && app->cfg.v_max_m_per_s > 0.0f &&
            fabsf(v) >= app->cfg.v_max_m_per_s && app->fd_used_n * v > 0.0f) {
            app->fd_used_n = 0.0f;
            app->sp.limited = EPAC_SP_LIMITED_V;
        }
    }
    if (st == EPAC_OK) {
        app->v_meas_m_per_s = v;
        /* a travel limit: brake now if the axis could not stop inside later */
        if (app->enabled && !app->sp.ramp &&
            (force_mode ? force_leaves_travel(app, epac_app_position_m(app), v,
                                              limit_force(app, app->fd_used_n))
                        : leaves_travel(app, epac_app_position_m(app), v))) {
            clear_force(app);
            app->fd_used_n = 0.0f;
            epac_setpoint_stop_f32(&app->sp, v, app->travel.a_brake_m_per_s2);
            app->events |= EPAC_APP_EV_TRAVEL;
            app->counters.travel_stops++;
        }
    }
    /* the force mode's set-point drives until a stop ramp runs */
    const bool by_force = force_mode && !app->sp.ramp;
    if (by_force) {
        app->vd_used_m_per_s = 0.0f;
        app->vd_dot_used_m_per_s2 = 0.0f;
    } else {
        /* the set-point in use: hold, v_max, a_max, a stop ramp */
        epac_setpoint_step_f32(&app->sp);
        app->vd_used_m_per_s = app->sp.vd_m_per_s;
        app->vd_dot_used_m_per_s2 = app->sp.ad_m_per_s2;
    }

    float force = 0.0f;
    if (st != EPAC_OK) {
        app->counters.sensor_faults++;
        st = EPAC_ERR_SENSOR;
    } else {
        if (app->enabled && app->cfg.v_max_m_per_s > 0.0f &&
            fabsf(v) > EPAC_OVERSPEED_FACTOR * app->cfg.v_max_m_per_s) {
            app->counters.overspeed++;
            st = EPAC_ERR_OVERSPEED;
            epac_compensator_skip_f32(&app->comp);   /* 0 N over this period */
        } else if (app->enabled && by_force) {
            st = epac_compensator_force_step_f32(&app->comp, v, app->fd_used_n, app->cfg.dt_s,
                                                 NULL);
            if (st == EPAC_OK) {
                force = app->comp.out.u_n;
            } else {
                app->counters.comp_faults++;
            }
        } else if (app->enabled) {
            const epac_comp_in_f32_t in = {
                .v_m_per_s = v,
                .vd_m_per_s = app->vd_used_m_per_s,
                .vd_dot_m_per_s2 = app->vd_dot_used_m_per_s2,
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

const epac_compensator_f32_t *epac_app_compensator(const epac_app_t *app)
{
    EPAC_ASSERT(app != NULL);
    return &app->comp;
}
