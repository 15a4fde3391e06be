/*
 * epac_drive.c - the drive proper: states, watchdog, parameters in force,
 * the tick and what it reports (see epac_drive.h).  Frames are the protocol
 * layer's business (epac_protocol.c), the transmit queue the queue's
 * (epac_txq.c), their wiring the node's (epac_node.c).
 */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "epac/epac_config.h"
#include "epac/epac_drive.h"
#include "epac/epac_status_fields.h"

const char *epac_drive_state_str(epac_drive_state_t s)
{
    switch (s) {
    case EPAC_STATE_SWITCH_ON_DISABLED: return "SwitchOnDisabled";
    case EPAC_STATE_OPERATION_ENABLED:  return "OperationEnabled";
    case EPAC_STATE_QUICK_STOP_ACTIVE:  return "QuickStopActive";
    case EPAC_STATE_FAULT:              return "Fault";
    case EPAC_STATE_STOPPING:           return "Stopping";
    }
    return "?";
}

const char *epac_drive_fault_str(epac_fault_t f)
{
    switch (f) {
    case EPAC_FAULT_NONE:      return "None";
    case EPAC_FAULT_WATCHDOG:  return "Watchdog";
    case EPAC_FAULT_SENSOR:    return "Sensor";
    case EPAC_FAULT_ACTUATOR:  return "Actuator";
    case EPAC_FAULT_DIVERGED:  return "Diverged";
    case EPAC_FAULT_CONFIG:    return "Config";
    case EPAC_FAULT_OVERSPEED: return "Overspeed";
    case EPAC_FAULT_TRAVEL_LIMIT: return "TravelLimit";
    }
    return "?";
}

const char *epac_drive_store_result_str(epac_store_result_t r)
{
    switch (r) {
    case EPAC_STORE_OK:               return "Ok";
    case EPAC_STORE_REFUSED_IN_STATE: return "RefusedInState";
    case EPAC_STORE_NO_STORE:         return "NoStore";
    case EPAC_STORE_EMPTY:            return "Empty";
    case EPAC_STORE_CORRUPT:          return "Corrupt";
    case EPAC_STORE_INVALID:          return "Invalid";
    case EPAC_STORE_IO_ERROR:         return "IoError";
    }
    return "?";
}

/* Control ticks per telemetry sample: the nearest whole number, >= 1.
 * Validation keeps telemetry_hz in {0} or [0.01 Hz, 1/dt] and dt in
 * [1e-5, 0.1] s, so the count is at most 1e7 and fits. */
static uint32_t telemetry_decimation(const epac_drive_config_t *dc, float dt_s)
{
    if (!(dc->telemetry_hz > 0.0f)) {
        return 0u;
    }
    const float r = roundf(1.0f / (dc->telemetry_hz * dt_s));
    return (r < 1.0f) ? 1u : (uint32_t)r;
}

/* Half a control period in microseconds, the tolerance of the drive's
 * period decisions (period_over). */
static uint32_t half_period_us(float dt_s)
{
    return (uint32_t)roundf(dt_s * 5.0e5f);   /* dt <= 0.1 s: at most 50 000 */
}

/* Microseconds from stamp `then` to `now` on the HAL's wrapping clock.  Both
 * are reads of the clock, `then` the earlier one, so the wrapped difference is
 * the time between them (up to 71 minutes); a stamp that lies ahead of now
 * (a call of the drive's API from outside the tick, after the tick's read)
 * counts as no time at all rather than as 71 minutes. */
static uint32_t elapsed_us(uint32_t now, uint32_t then)
{
    const uint32_t d = now - then;
    return (d > 0x7FFFFFFFu) ? 0u : d;
}

/* Is a period of period_us over after elapsed_us?  Decided to the tick: the
 * clock runs while a tick runs (a free-running timer, the interrupt's
 * latency), so stamps taken in different ticks lie a few microseconds off
 * whole periods; half a control period of tolerance keeps every decision on
 * the tick where a clock held still would put it. */
static bool period_over(const epac_drive_t *d, uint32_t elapsed, uint32_t period_us)
{
    return elapsed + d->half_period_us >= period_us;   /* both < 2^31 */
}

/* The braking deceleration a_b of stops and travel limits: a_max, and half
 * of what the force limit gives the mass, whichever is smaller; 0 when both
 * are off (validation then refuses stop_cat 1 and travel limits). */
static float brake_decel(const epac_drive_t *d)
{
    float a = d->dcfg.a_max_m_per_s2;
    const float f = d->app.cfg.force_max_n;
    if (f > 0.0f) {
        const float a_force = 0.5f * f / d->app.cfg.model.mass_kg;
        a = (a > 0.0f && a < a_force) ? a : a_force;
    }
    return a;
}

/* The drive's motion settings into the application: a_max, the encoder's
 * resolution, the travel limits with the braking deceleration. */
static void apply_motion(epac_drive_t *d)
{
    const epac_drive_config_t *c = &d->dcfg;
    const float a_b = brake_decel(d);
    const epac_app_travel_t t = {
        .on = c->pos_min_m < c->pos_max_m && a_b > 0.0f,
        .pos_min_m = c->pos_min_m,
        .pos_max_m = c->pos_max_m,
        .a_brake_m_per_s2 = a_b,
    };
    d->brake_m_per_s2 = a_b;
    epac_app_set_motion(&d->app, c->a_max_m_per_s2, c->board.enc_res_m, &t);
}

static bool board_equal(const epac_board_config_t *a, const epac_board_config_t *b)
{
    return a->enc_res_m == b->enc_res_m && a->enc_dir == b->enc_dir &&
           a->amp_n_per_v == b->amp_n_per_v && a->amp_offset_v == b->amp_offset_v &&
           a->enable_active_high == b->enable_active_high;
}

/* The port takes the board settings; a refusal names the board's first
 * parameter when the port names none. */
static epac_status_t configure_board(const epac_board_config_t *b, epac_param_id_t *bad_param)
{
    epac_param_id_t bad = EPAC_PARAM_NONE;
    const epac_status_t st = epac_hal_board_configure(b, &bad);
    if (st != EPAC_OK && bad_param != NULL) {
        *bad_param = (bad != EPAC_PARAM_NONE) ? bad : EPAC_PARAM_AMP_N_PER_V;
    }
    return st;
}

epac_status_t epac_drive_init(epac_drive_t *d, const epac_config_f32_t *cfg,
                              const epac_drive_config_t *dcfg,
                              epac_param_id_t *bad_param)
{
    EPAC_ASSERT(d != NULL && cfg != NULL && dcfg != NULL);
    memset(d, 0, sizeof(*d));
    /* a known state first: off until Enable (and the board's settings are
     * only ever changed with the stage off) */
    (void)epac_hal_motor_enable(false);
    const epac_settings_t s = {.comp = *cfg, .drive = *dcfg};
    epac_status_t st = epac_settings_validate(&s, bad_param);
    if (st == EPAC_OK) {
        st = configure_board(&dcfg->board, bad_param);   /* the port's limit may follow it */
    }
    if (st == EPAC_OK) {
        st = epac_app_init(&d->app, cfg, bad_param);
    }
    if (st != EPAC_OK) {
        return st;
    }
    d->dcfg = *dcfg;
    d->factory = s;   /* what a factory reset puts back */
    epac_param_stage_init(&d->stage);
    d->frozen_reported = epac_compensator_frozen_count(&d->app.comp);
    apply_motion(d);
    d->state = EPAC_STATE_SWITCH_ON_DISABLED;
    d->fault = EPAC_FAULT_NONE;
    d->telemetry_decim = telemetry_decimation(&d->dcfg, d->app.cfg.dt_s);
    d->half_period_us = half_period_us(d->app.cfg.dt_s);
    d->port_reported.clock = EPAC_CLOCK_CRYSTAL;   /* the nominal status */
    d->port = d->port_reported;

    /* the stored settings replace the defaults, all or nothing */
    (void)epac_drive_param_load(d, &d->store_boot);
    return EPAC_OK;
}

/* Put settings s (validated) in force while disabled, all or nothing: the
 * board's settings go to the port first (its force limit may follow them),
 * then the application is rebuilt (estimates reset, as at every Enable;
 * the position kept) unless only drive settings changed, which apply at
 * once.  A refusal (the port's) leaves everything as it was. */
static epac_status_t put_in_force(epac_drive_t *d, const epac_settings_t *s, bool comp_changed,
                                  epac_param_id_t *bad_param)
{
    const bool board_changed = !board_equal(&s->drive.board, &d->dcfg.board);
    if (board_changed) {
        const epac_status_t st = configure_board(&s->drive.board, bad_param);
        if (st != EPAC_OK) {
            return st;
        }
    }
    if (comp_changed || board_changed) {
        const epac_status_t st = epac_app_rebuild(&d->app, &s->comp, bad_param);
        if (st != EPAC_OK) {
            if (board_changed) {
                (void)configure_board(&d->dcfg.board, NULL);   /* back as it was */
            }
            return st;
        }
        d->frozen_reported = epac_compensator_frozen_count(&d->app.comp);
    }
    d->dcfg = s->drive;
    d->telemetry_decim = telemetry_decimation(&d->dcfg, d->app.cfg.dt_s);
    apply_motion(d);
    return EPAC_OK;
}

static bool is_enabled_state(epac_drive_state_t s)
{
    return s == EPAC_STATE_OPERATION_ENABLED || s == EPAC_STATE_STOPPING;
}

/* The one place the state changes: the application and the power stage
 * follow it, so that the application drives exactly in OperationEnabled
 * and Stopping.  Entering them: the estimator is reset and the set-point
 * starts from the measured velocity (0 N until the first control output),
 * and the stage is switched on; leaving: 0 N first, then the stage off.
 * Returns false when the stage refused to switch on (the caller then
 * faults the drive). */
static bool set_state(epac_drive_t *d, epac_drive_state_t s)
{
    const bool was_enabled = is_enabled_state(d->state);
    const bool enabled = is_enabled_state(s);
    if (s != d->state) {
        d->state_changed = true;   /* a heartbeat reports it in this tick */
    }
    if (s != EPAC_STATE_SWITCH_ON_DISABLED) {
        /* a stage lives only while disabled: an Enable or EmergencyStop
         * discards it, and a later Commit is told so */
        epac_param_stage_close(&d->stage, EPAC_STAGE_END_STATE);
    }
    d->state = s;
    epac_app_enable(&d->app, enabled);   /* 0 N at once otherwise */
    return enabled == was_enabled || epac_hal_motor_enable(enabled) == EPAC_OK || !enabled;
}

/* A fault that cuts at once (the control cannot be trusted, or the stop
 * category is 0): FAULT, 0 N, the stage off.  The first cause stays. */
static void enter_fault(epac_drive_t *d, epac_fault_t fault)
{
    if (d->state == EPAC_STATE_FAULT || d->state == EPAC_STATE_QUICK_STOP_ACTIVE) {
        return;   /* the first cause stays */
    }
    if (d->fault == EPAC_FAULT_NONE) {
        d->fault = fault;   /* a stop toward a fault keeps its own cause */
    }
    (void)set_state(d, EPAC_STATE_FAULT);
}

/* Stop toward target (SWITCH_ON_DISABLED, QUICK_STOP_ACTIVE or FAULT with
 * fault): category 1 (stop_cat, or always for a travel limit) decelerates
 * in STOPPING first; category 0 enters target at once.  A stop under way
 * goes on with the stronger target (QuickStop over Disable, a fault over
 * both); its cause stays the first. */
static void begin_stop(epac_drive_t *d, epac_drive_state_t target, epac_fault_t fault,
                       bool cat1)
{
    if (d->state == EPAC_STATE_STOPPING) {
        if (target == EPAC_STATE_FAULT || d->stop_target == EPAC_STATE_SWITCH_ON_DISABLED) {
            d->stop_target = target;
        }
        if (d->fault == EPAC_FAULT_NONE) {
            d->fault = fault;
        }
        return;
    }
    if (!cat1 || d->brake_m_per_s2 <= 0.0f) {
        if (target == EPAC_STATE_FAULT) {
            enter_fault(d, fault);
        } else {
            (void)set_state(d, target);
        }
        return;
    }
    if (d->fault == EPAC_FAULT_NONE) {
        d->fault = fault;   /* reported while it stops */
    }
    d->stop_target = target;
    d->stop_ticks = 0u;
    epac_app_stop(&d->app, d->brake_m_per_s2);   /* from the measured velocity */
    (void)set_state(d, EPAC_STATE_STOPPING);
}

static bool stop_cat1(const epac_drive_t *d)
{
    return d->dcfg.stop_cat == EPAC_STOP_CAT1;
}

epac_status_t epac_drive_command(epac_drive_t *d, epac_drive_cmd_t cmd)
{
    EPAC_ASSERT(d != NULL);
    switch (cmd) {
    case EPAC_DRIVE_CMD_ENABLE:
        if (d->state == EPAC_STATE_OPERATION_ENABLED) {
            return EPAC_OK;
        }
        if (d->state != EPAC_STATE_SWITCH_ON_DISABLED) {
            return EPAC_ERR_STATE;   /* Stopping included: the stop ends first */
        }
        if (d->app.travel.on && !d->app.pos_valid) {
            return EPAC_ERR_STATE;   /* travel limits, and no position to keep them */
        }
        d->last_setvel_us = epac_hal_time_us();   /* the watchdog starts now */
        d->sensor_fault_run = 0u;
        if (!set_state(d, EPAC_STATE_OPERATION_ENABLED)) {
            enter_fault(d, EPAC_FAULT_ACTUATOR);   /* and the stage off again */
            return EPAC_ERR_ACTUATOR;
        }
        return EPAC_OK;
    case EPAC_DRIVE_CMD_DISABLE:
        if (d->state == EPAC_STATE_OPERATION_ENABLED) {
            begin_stop(d, EPAC_STATE_SWITCH_ON_DISABLED, EPAC_FAULT_NONE, stop_cat1(d));
        }
        return (d->state == EPAC_STATE_SWITCH_ON_DISABLED ||
                (d->state == EPAC_STATE_STOPPING &&
                 d->stop_target == EPAC_STATE_SWITCH_ON_DISABLED)) ? EPAC_OK : EPAC_ERR_STATE;
    case EPAC_DRIVE_CMD_CLEAR_FAULT:
        if (d->state == EPAC_STATE_FAULT || d->state == EPAC_STATE_QUICK_STOP_ACTIVE) {
            d->fault = EPAC_FAULT_NONE;
            (void)set_state(d, EPAC_STATE_SWITCH_ON_DISABLED);
        }
        return (d->state == EPAC_STATE_SWITCH_ON_DISABLED) ? EPAC_OK : EPAC_ERR_STATE;
    case EPAC_DRIVE_CMD_EMERGENCY_STOP:
        if (is_enabled_state(d->state)) {
            begin_stop(d, EPAC_STATE_QUICK_STOP_ACTIVE, EPAC_FAULT_NONE, stop_cat1(d));
        } else {
            (void)set_state(d, EPAC_STATE_QUICK_STOP_ACTIVE);   /* latched until ClearFault */
        }
        return EPAC_OK;
    }
    return EPAC_ERR_RANGE;
}

static bool force_mode(const epac_drive_t *d)
{
    return d->app.cfg.mode == EPAC_MODE_FORCE;
}

epac_status_t epac_drive_set_velocity(epac_drive_t *d, float vd_m_per_s, float vd_dot_m_per_s2)
{
    EPAC_ASSERT(d != NULL);
    if (d->state == EPAC_STATE_STOPPING || force_mode(d)) {
        /* a stop ramp runs, or the force mode: the set-point would not be used */
        return EPAC_ERR_STATE;
    }
    const epac_status_t st = epac_app_set_setpoint(&d->app, vd_m_per_s, vd_dot_m_per_s2);
    if (st == EPAC_OK) {
        d->last_setvel_us = epac_hal_time_us();   /* the only call that feeds the watchdog */
    }
    return st;
}

epac_status_t epac_drive_set_force(epac_drive_t *d, float f_n, float f_rate_n_per_s)
{
    EPAC_ASSERT(d != NULL);
    if (d->state != EPAC_STATE_OPERATION_ENABLED || !force_mode(d)) {
        /* another mode, a stop ramp runs, or the stage is off: the force
         * would not be used (and an Enable starts from 0 N) */
        return EPAC_ERR_STATE;
    }
    const epac_status_t st = epac_app_set_force(&d->app, f_n, f_rate_n_per_s);
    if (st == EPAC_OK) {
        d->last_setvel_us = epac_hal_time_us();   /* feeds the watchdog as SetVelocity does */
    }
    return st;
}

void epac_drive_settings(const epac_drive_t *d, epac_settings_t *s)
{
    EPAC_ASSERT(d != NULL && s != NULL);
    s->comp = d->app.cfg;
    s->drive = d->dcfg;
}

epac_status_t epac_drive_param_read(const epac_drive_t *d, epac_param_id_t id, float *value)
{
    EPAC_ASSERT(d != NULL && value != NULL);
    const epac_param_info_t *info = epac_param_info(id);
    if (info == NULL) {
        return EPAC_ERR_UNKNOWN_PARAM;
    }
    /* straight from the settings in force, no copy (this runs in the tick) */
    return ((info->flags & EPAC_PF_DRIVE) != 0u) ? epac_drive_config_get(&d->dcfg, id, value)
                                                 : epac_param_get_f32(&d->app.cfg, id, value);
}

/* A refusal's reason without a constraint (the id, the state). */
static void fault_none(epac_param_fault_t *fault, epac_param_id_t id)
{
    if (fault != NULL) {
        *fault = (epac_param_fault_t){id, EPAC_CONSTRAINT_NONE, 0.0f};
    }
}

/* Settings s, changed from those in force, checked as a whole and put in
 * force (all or nothing); *fault says why not.  comp_changed: a
 * compensator parameter is among the changes (the application is rebuilt). */
static epac_status_t check_and_apply(epac_drive_t *d, const epac_settings_t *s, bool comp_changed,
                                     epac_param_fault_t *fault)
{
    epac_param_fault_t f;
    epac_status_t st = epac_settings_check(s, &f);
    if (st == EPAC_OK) {
        epac_param_id_t bad = EPAC_PARAM_NONE;
        st = put_in_force(d, s, comp_changed, &bad);
        if (st != EPAC_OK) {
            /* the port's refusal (its board settings, its force limit) */
            f = (epac_param_fault_t){bad, EPAC_CONSTRAINT_PORT, 0.0f};
        }
    }
    if (fault != NULL) {
        *fault = f;
    }
    return st;
}

epac_status_t epac_drive_param_write_fault(epac_drive_t *d, epac_param_id_t id, float value,
                                           epac_param_fault_t *fault)
{
    EPAC_ASSERT(d != NULL);
    fault_none(fault, id);
    const epac_param_info_t *info = epac_param_info(id);
    if (info == NULL) {
        return EPAC_ERR_UNKNOWN_PARAM;
    }
    if ((info->flags & EPAC_PF_READ_ONLY) != 0u) {
        return EPAC_ERR_READ_ONLY;
    }
    if (d->state != EPAC_STATE_SWITCH_ON_DISABLED) {
        return EPAC_ERR_STATE;
    }
    if (d->stage.open) {
        if (fault != NULL) {
            *fault = (epac_param_fault_t){id, EPAC_CONSTRAINT_STAGE_OPEN, (float)d->stage.count};
        }
        return EPAC_ERR_STAGE_OPEN;
    }
    /* the same checks as at init, on a copy: nothing changes unless all pass */
    epac_settings_t *s = &d->scratch;
    epac_drive_settings(d, s);
    epac_status_t st = epac_param_check_value(info, value, fault);
    if (st == EPAC_OK) {
        (void)epac_settings_set(s, id, value);   /* in range: cannot fail */
        /* disabled, so the rebuild is safe: it applies at once, and an
         * Enable that follows in the same tick enables the new compensator;
         * the port's refusal (EPAC_ERR_PORT) leaves everything as it was */
        st = check_and_apply(d, s, (info->flags & EPAC_PF_DRIVE) == 0u, fault);
    }
    if (st != EPAC_OK) {
        return st;
    }
    d->counters.param_writes++;
    return EPAC_OK;
}

epac_status_t epac_drive_param_write(epac_drive_t *d, epac_param_id_t id, float value,
                                     epac_param_id_t *bad_param)
{
    epac_param_fault_t f;
    const epac_status_t st = epac_drive_param_write_fault(d, id, value, &f);
    if (bad_param != NULL) {
        *bad_param = f.param;
    }
    return st;
}

/* ---- atomic parameter sets ----------------------------------------------------- */

epac_status_t epac_drive_stage_begin(epac_drive_t *d)
{
    EPAC_ASSERT(d != NULL);
    if (d->state != EPAC_STATE_SWITCH_ON_DISABLED) {
        return EPAC_ERR_STATE;
    }
    return epac_param_stage_begin(&d->stage, epac_hal_time_us());
}

epac_status_t epac_drive_stage_put(epac_drive_t *d, epac_param_id_t id, float value,
                                   epac_param_fault_t *fault)
{
    EPAC_ASSERT(d != NULL);
    fault_none(fault, id);
    if (!d->stage.open) {
        if (fault != NULL) {
            fault->constraint = (epac_constraint_t)d->stage.last_end;
        }
        return EPAC_ERR_NO_STAGE;
    }
    if (d->state != EPAC_STATE_SWITCH_ON_DISABLED) {
        return EPAC_ERR_STATE;   /* not reached: leaving it closes the stage */
    }
    const epac_param_info_t *info = epac_param_info(id);
    if (info == NULL) {
        return EPAC_ERR_UNKNOWN_PARAM;
    }
    if ((info->flags & EPAC_PF_READ_ONLY) != 0u) {
        return EPAC_ERR_READ_ONLY;
    }
    const epac_status_t st = epac_param_check_value(info, value, fault);
    if (st != EPAC_OK) {
        epac_param_stage_touch(&d->stage, epac_hal_time_us());
        return st;
    }
    return epac_param_stage_put(&d->stage, id, value, epac_hal_time_us());
}

epac_status_t epac_drive_stage_commit(epac_drive_t *d, uint32_t count, epac_param_fault_t *fault,
                                      uint32_t *applied)
{
    EPAC_ASSERT(d != NULL);
    fault_none(fault, EPAC_PARAM_NONE);
    if (applied != NULL) {
        *applied = 0u;
    }
    epac_param_stage_t *stg = &d->stage;
    if (!stg->open) {
        if (fault != NULL) {
            fault->constraint = (epac_constraint_t)stg->last_end;
        }
        return EPAC_ERR_NO_STAGE;
    }
    const uint32_t n = stg->count;
    if (applied != NULL) {
        *applied = n;
    }
    epac_status_t st = EPAC_OK;
    if (d->state != EPAC_STATE_SWITCH_ON_DISABLED) {
        st = EPAC_ERR_STATE;   /* not reached: leaving it closes the stage */
    } else if (count != n) {
        st = EPAC_ERR_COUNT;
        if (fault != NULL) {
            *fault = (epac_param_fault_t){EPAC_PARAM_NONE, EPAC_CONSTRAINT_STAGE_COUNT, (float)n};
        }
    } else {
        /* the settings in force with every staged value, checked once */
        epac_settings_t *s = &d->scratch;
        epac_drive_settings(d, s);
        bool comp_changed = false;
        for (uint32_t i = 0u; i < n; i++) {
            const epac_param_id_t id = (epac_param_id_t)stg->entries[i].id;
            (void)epac_settings_set(s, id, stg->entries[i].value);   /* checked when staged */
            comp_changed = comp_changed || (epac_param_info(id)->flags & EPAC_PF_DRIVE) == 0u;
        }
        st = check_and_apply(d, s, comp_changed, fault);
    }
    epac_param_stage_close(stg, EPAC_STAGE_END_COMMITTED);
    if (st != EPAC_OK) {
        stg->counters.refused++;
        return st;
    }
    stg->counters.commits++;
    d->counters.param_writes += n;
    return EPAC_OK;
}

epac_status_t epac_drive_stage_abort(epac_drive_t *d, uint32_t *discarded)
{
    EPAC_ASSERT(d != NULL);
    if (discarded != NULL) {
        *discarded = d->stage.count;
    }
    if (!d->stage.open) {
        return EPAC_ERR_NO_STAGE;
    }
    epac_param_stage_close(&d->stage, EPAC_STAGE_END_ABORTED);
    return EPAC_OK;
}

epac_status_t epac_drive_param_defaults(epac_drive_t *d, epac_param_fault_t *fault)
{
    EPAC_ASSERT(d != NULL);
    fault_none(fault, EPAC_PARAM_NONE);
    if (d->state != EPAC_STATE_SWITCH_ON_DISABLED) {
        return EPAC_ERR_STATE;
    }
    if (d->stage.open) {
        if (fault != NULL) {
            *fault = (epac_param_fault_t){EPAC_PARAM_NONE, EPAC_CONSTRAINT_STAGE_OPEN,
                                          (float)d->stage.count};
        }
        return EPAC_ERR_STAGE_OPEN;
    }
    d->scratch = d->factory;
    const epac_status_t st = check_and_apply(d, &d->scratch, true, fault);
    if (st == EPAC_OK) {
        d->defaults_applied++;
    }
    return st;
}

const epac_param_stage_t *epac_drive_stage(const epac_drive_t *d)
{
    EPAC_ASSERT(d != NULL);
    return &d->stage;
}

/* ---- the parameter store --------------------------------------------------------- */

static void report(epac_store_report_t *rep, epac_store_result_t result, size_t count,
                   epac_param_id_t bad, uint32_t seq)
{
    if (rep != NULL) {
        rep->result = result;
        rep->count = (uint8_t)((count > 255u) ? 255u : count);
        rep->bad_param = bad;
        rep->seq = seq;
    }
}

/* A HAL store status -> the report's result. */
static epac_store_result_t store_result(epac_status_t st)
{
    switch (st) {
    case EPAC_OK:              return EPAC_STORE_OK;
    case EPAC_ERR_STATE:       return EPAC_STORE_REFUSED_IN_STATE;
    case EPAC_ERR_UNSUPPORTED: return EPAC_STORE_NO_STORE;
    case EPAC_ERR_EMPTY:       return EPAC_STORE_EMPTY;
    default:                   return EPAC_STORE_IO_ERROR;
    }
}

epac_status_t epac_drive_param_save(epac_drive_t *d, epac_store_report_t *rep)
{
    EPAC_ASSERT(d != NULL);
    if (d->state != EPAC_STATE_SWITCH_ON_DISABLED) {
        report(rep, EPAC_STORE_REFUSED_IN_STATE, 0u, EPAC_PARAM_NONE, 0u);
        return EPAC_ERR_STATE;
    }
    epac_drive_settings(d, &d->scratch);
    const uint32_t seq = d->store_seq + 1u;
    size_t len = 0u;
    size_t count = 0u;
    epac_status_t st = epac_param_record_write(&d->scratch, true, seq, d->record,
                                               sizeof(d->record), &len, &count);
    if (st == EPAC_OK) {
        st = epac_hal_param_store_write(d->record, len);
    }
    if (st != EPAC_OK) {
        report(rep, store_result(st), count, EPAC_PARAM_NONE, seq);
        return st;
    }
    d->store_seq = seq;
    d->store_bad = false;   /* the store now holds the settings in force */
    d->counters.param_saves++;
    report(rep, EPAC_STORE_OK, count, EPAC_PARAM_NONE, seq);
    return EPAC_OK;
}

epac_status_t epac_drive_param_load(epac_drive_t *d, epac_store_report_t *rep)
{
    EPAC_ASSERT(d != NULL);
    if (d->state != EPAC_STATE_SWITCH_ON_DISABLED || d->stage.open) {
        report(rep, EPAC_STORE_REFUSED_IN_STATE, 0u, EPAC_PARAM_NONE, 0u);
        return EPAC_ERR_STATE;
    }
    size_t len = 0u;
    epac_status_t st = epac_hal_param_store_read(d->record, sizeof(d->record), &len);
    if (st == EPAC_OK && len > sizeof(d->record)) {
        st = EPAC_ERR_INPUT;   /* a port that overstates what it read */
    }
    if (st != EPAC_OK) {
        const epac_store_result_t r = store_result(st);
        if (r == EPAC_STORE_IO_ERROR) {
            d->store_bad = true;
        }
        report(rep, r, 0u, EPAC_PARAM_NONE, 0u);
        return st;
    }
    /* the same checks as a parameter write, on a copy */
    epac_drive_settings(d, &d->scratch);
    uint32_t seq = 0u;
    size_t count = 0u;
    epac_param_id_t bad = EPAC_PARAM_NONE;
    st = epac_param_record_apply_entries(&d->scratch, d->record, len, false, &seq, &count, &bad);
    if (st == EPAC_OK) {
        st = epac_settings_validate(&d->scratch, &bad);   /* all or nothing */
    }
    if (st == EPAC_OK) {
        st = put_in_force(d, &d->scratch, true, &bad);
    }
    if (st != EPAC_OK) {
        /* a port that hands over no record where it said there is one, or a
         * damaged one, is a corrupt store; a record whose values the checks
         * refuse is an invalid one */
        const bool corrupt = st == EPAC_ERR_INPUT || st == EPAC_ERR_EMPTY;
        d->store_bad = true;
        report(rep, corrupt ? EPAC_STORE_CORRUPT : EPAC_STORE_INVALID, count,
               corrupt ? EPAC_PARAM_NONE : bad, seq);
        return st;
    }
    d->store_seq = seq;
    d->store_bad = false;
    d->counters.param_loads++;
    report(rep, EPAC_STORE_OK, count, EPAC_PARAM_NONE, seq);
    return EPAC_OK;
}

/* one assignment per field of epac_status_fields.h, from its source */
#define STATUS_COPY_U8(m, src) st->m = (src);
#define STATUS_COPY_BOOL(m, src) st->m = (src);
#define STATUS_COPY_E8(m, src) st->m = (src);
#define STATUS_COPY_ID8(m, src) st->m = (src);
#define STATUS_COPY_U32(m, src) st->m = (src);
#define STATUS_COPY_F32(m, src) st->m = (src);
#define STATUS_COPY_PAD8(m, src)
#define STATUS_COPY(kind, m, t, max, src, jo, jn) STATUS_COPY_##kind(m, src)

/* ... and the link's fields, which are the node's, 0 */
#define STATUS_ZERO(kind, m, t, max, src, jo, jn) st->m = 0u;

void epac_drive_status(const epac_drive_t *d, epac_drive_status_t *st)
{
    EPAC_ASSERT(d != NULL && st != NULL);
    const epac_comp_out_f32_t *o = &d->app.comp.out;
    EPAC_STATUS_DRIVE_FIELDS_A(STATUS_COPY)
    EPAC_STATUS_LINK_FIELDS(STATUS_ZERO)
    EPAC_STATUS_DRIVE_FIELDS_B(STATUS_COPY)
}

epac_drive_state_t epac_drive_state(const epac_drive_t *d)
{
    EPAC_ASSERT(d != NULL);
    return d->state;
}

epac_fault_t epac_drive_fault(const epac_drive_t *d)
{
    EPAC_ASSERT(d != NULL);
    return d->fault;
}

uint8_t epac_drive_node_id(const epac_drive_t *d)
{
    EPAC_ASSERT(d != NULL);
    return d->dcfg.node_id;
}

bool epac_drive_watchdog_on(const epac_drive_t *d)
{
    EPAC_ASSERT(d != NULL);
    return d->dcfg.watchdog_ms > 0u;
}

bool epac_drive_store_bad(const epac_drive_t *d)
{
    EPAC_ASSERT(d != NULL);
    return d->store_bad;
}

const epac_port_status_t *epac_drive_port(const epac_drive_t *d)
{
    EPAC_ASSERT(d != NULL);
    return &d->port;
}

const epac_store_report_t *epac_drive_store_boot(const epac_drive_t *d)
{
    EPAC_ASSERT(d != NULL);
    return &d->store_boot;
}

void epac_drive_sample(const epac_drive_t *d, epac_drive_sample_t *s)
{
    EPAC_ASSERT(d != NULL && s != NULL);
    const epac_comp_out_f32_t *o = &d->app.comp.out;
    s->v_m_per_s = d->app.v_meas_m_per_s;
    s->vd_m_per_s = d->app.vd_used_m_per_s;
    s->u_n = d->app.u_n;
    s->alpha_hat = o->alpha_hat;
    s->zhat_m = o->zhat_m;
    s->e_o_m_per_s = o->e_o_m_per_s;
    s->pos_m = epac_app_position_m(&d->app);
    s->pos_valid = d->app.pos_valid;
    s->state = d->state;
    s->fault = d->fault;
    s->saturated = is_enabled_state(d->state) && o->saturated;
    s->model_bad = is_enabled_state(d->state) && epac_compensator_model_bad(&d->app.comp);
    s->travel_brake = d->state == EPAC_STATE_STOPPING &&
                      d->stop_target == EPAC_STATE_FAULT && d->fault == EPAC_FAULT_TRAVEL_LIMIT;
    s->setpoint_limited = d->app.sp.limited != 0u;
}

/* Map the control tick's status to the drive's faults (enabled only):
 * those that make the control untrustworthy cut at once.  Returns the
 * tick's EPAC_DRIVE_EV_SATURATED. */
static epac_drive_events_t check_tick(epac_drive_t *d, epac_status_t st)
{
    if (st == EPAC_ERR_SENSOR) {
        if (++d->sensor_fault_run >= EPAC_SENSOR_FAULT_TICKS) {
            enter_fault(d, EPAC_FAULT_SENSOR);
        }
    } else {
        d->sensor_fault_run = 0u;
    }
    if (st == EPAC_ERR_ACTUATOR) {
        enter_fault(d, EPAC_FAULT_ACTUATOR);
    } else if (st == EPAC_ERR_OVERSPEED) {
        enter_fault(d, EPAC_FAULT_OVERSPEED);
    } else if (st == EPAC_ERR_DIVERGED || st == EPAC_ERR_STATE) {
        enter_fault(d, EPAC_FAULT_DIVERGED);
    }
    return d->app.comp.out.saturated ? EPAC_DRIVE_EV_SATURATED : 0u;
}

/* Standstill at the end of a stop: below two counts per period (what the
 * encoder can tell from 0) or 0.1 mm/s [m/s]. */
static float still_m_per_s(const epac_drive_t *d)
{
    return 2.0f * d->dcfg.board.enc_res_m / d->app.cfg.dt_s + 1.0e-4f;
}

/* A stop in progress: once its ramp reached 0 and the axis stands still,
 * or EPAC_STOP_SETTLE_S after the ramp ended whatever the axis does, the
 * force is cut and the stop's target entered. */
static void progress_stop(epac_drive_t *d)
{
    if (d->state != EPAC_STATE_STOPPING || !epac_setpoint_ramp_done(&d->app.sp)) {
        return;
    }
    d->stop_ticks++;
    const float settle_ticks = EPAC_STOP_SETTLE_S / d->app.cfg.dt_s;
    if (fabsf(d->app.v_meas_m_per_s) <= still_m_per_s(d) || (float)d->stop_ticks >= settle_ticks) {
        (void)set_state(d, d->stop_target);   /* 0 N, the stage off */
    }
}

static bool port_status_equal(const epac_port_status_t *a, const epac_port_status_t *b)
{
    return a->can_tec == b->can_tec && a->can_rec == b->can_rec &&
           a->can_error_passive == b->can_error_passive && a->can_bus_off == b->can_bus_off &&
           a->can_bus_off_count == b->can_bus_off_count &&
           a->can_rx_overflow == b->can_rx_overflow && a->tick_overruns == b->tick_overruns &&
           a->clock == b->clock;
}

/* Poll the port; EPAC_DRIVE_EV_PORT_ALARM when it is in trouble now
 * (bus-off, error passive, a fallback clock) or lost something since the
 * last report (bus-off entries, received frames, control periods), else 0. */
static epac_drive_events_t poll_port(epac_drive_t *d)
{
    epac_port_status_t *p = &d->port;
    epac_hal_port_status(p);
    const epac_port_status_t *r = &d->port_reported;
    if (p->can_bus_off || p->can_error_passive || p->clock != EPAC_CLOCK_CRYSTAL ||
        p->can_bus_off_count != r->can_bus_off_count ||
        p->can_rx_overflow != r->can_rx_overflow || p->tick_overruns != r->tick_overruns) {
        return EPAC_DRIVE_EV_PORT_ALARM;
    }
    return 0u;
}

epac_status_t epac_drive_tick(epac_drive_t *d, epac_drive_events_t *events)
{
    EPAC_ASSERT(d != NULL && events != NULL);
    d->tick_count++;
    /* the tick's time, read after the period's frames (the node hands them
     * to the protocol first): every stamp they took (SetVelocity, Enable)
     * lies before it, however the clock ran */
    d->now_us = epac_hal_time_us();

    if (d->state == EPAC_STATE_OPERATION_ENABLED && d->dcfg.watchdog_ms > 0u &&
        period_over(d, elapsed_us(d->now_us, d->last_setvel_us), d->dcfg.watchdog_ms * 1000u)) {
        d->counters.watchdog_trips++;
        begin_stop(d, EPAC_STATE_FAULT, EPAC_FAULT_WATCHDOG, stop_cat1(d));
    }

    if (epac_param_stage_is_stale(&d->stage, d->now_us, EPAC_PARAM_STAGE_TIMEOUT_MS * 1000u)) {
        epac_param_stage_close(&d->stage, EPAC_STAGE_END_EXPIRED);   /* a master gone */
    }

    epac_drive_events_t ev = 0u;
    const epac_status_t st = epac_app_tick(&d->app);   /* 0 N unless enabled */
    if (is_enabled_state(d->state)) {
        if ((d->app.events & EPAC_APP_EV_TRAVEL) != 0u) {
            /* the ramp runs already, from this tick on: always category 1
             * (a cut would let the axis coast into the end) */
            d->counters.travel_stops++;
            begin_stop(d, EPAC_STATE_FAULT, EPAC_FAULT_TRAVEL_LIMIT, true);
        }
        ev |= check_tick(d, st);
        progress_stop(d);
    }

    /* samples on ticks 0, decim, 2 decim, ...: in step with the drive's t = 0 */
    if (d->telemetry_decim > 0u && ((d->tick_count - 1u) % d->telemetry_decim) == 0u) {
        d->counters.telemetry_samples++;
        ev |= EPAC_DRIVE_EV_TELEMETRY;
    }
    /* periodic, and at once on every change of state, so that a log shows
     * each state's stretch to the tick */
    if (!d->heartbeat_sent || d->state_changed ||
        period_over(d, elapsed_us(d->now_us, d->last_heartbeat_us), d->dcfg.heartbeat_ms * 1000u)) {
        ev |= EPAC_DRIVE_EV_HEARTBEAT | poll_port(d);
        if (d->state_changed) {
            ev |= EPAC_DRIVE_EV_STATE_CHANGED;
        }
        d->counters.heartbeats++;
        /* an anti-windup hold since the last heartbeat: the count moved
         * (it only grows between rebuilds, which take the new start) */
        const uint32_t frozen = epac_compensator_frozen_count(&d->app.comp);
        if (frozen != d->frozen_reported) {
            ev |= EPAC_DRIVE_EV_ADAPT_FROZEN;
            d->frozen_reported = frozen;
        }
        if (!port_status_equal(&d->port, &d->port_reported)) {
            /* the PortStatus follows its heartbeat when anything changed */
            d->port_reported = d->port;
            d->counters.port_reports++;
            ev |= EPAC_DRIVE_EV_PORT_STATUS;
        }
        d->heartbeat_sent = true;
        d->state_changed = false;
        d->last_heartbeat_us = d->now_us;
    }
    *events = ev;
    return st;
}

bool epac_drive_estimates(const epac_drive_t *d, epac_robust_estimates_t *e)
{
    EPAC_ASSERT(d != NULL && e != NULL);
    return epac_compensator_estimates(&d->app.comp, e);
}
