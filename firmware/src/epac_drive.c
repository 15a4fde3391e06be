/*
 * epac_drive.c - the drive proper: states, watchdog, parameters in force,
 * the tick (see epac_drive.h).  Frames are the protocol layer's business
 * (epac_protocol.c), the transmit queue the queue's (epac_txq.c).
 */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "epac/epac_config.h"
#include "epac/epac_drive.h"

const char *epac_drive_state_str(epac_drive_state_t s)
{
    switch (s) {
    case EPAC_STATE_SWITCH_ON_DISABLED: return "SwitchOnDisabled";
    case EPAC_STATE_OPERATION_ENABLED:  return "OperationEnabled";
    case EPAC_STATE_QUICK_STOP_ACTIVE:  return "QuickStopActive";
    case EPAC_STATE_FAULT:              return "Fault";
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

epac_status_t epac_drive_init(epac_drive_t *d, const epac_config_f32_t *cfg,
                              const epac_drive_config_t *dcfg,
                              epac_param_id_t *bad_param)
{
    EPAC_ASSERT(d != NULL && cfg != NULL && dcfg != NULL);
    memset(d, 0, sizeof(*d));
    epac_status_t st = epac_drive_config_validate(dcfg, cfg->dt_s, bad_param);
    if (st == EPAC_OK) {
        st = epac_app_init(&d->app, cfg, bad_param);
    }
    if (st != EPAC_OK) {
        return st;
    }
    d->dcfg = *dcfg;
    d->state = EPAC_STATE_SWITCH_ON_DISABLED;
    d->fault = EPAC_FAULT_NONE;
    d->telemetry_decim = telemetry_decimation(&d->dcfg, d->app.cfg.dt_s);
    d->half_period_us = half_period_us(d->app.cfg.dt_s);
    epac_protocol_init(&d->proto);
    epac_txq_init(&d->txq);
    d->port_reported.clock = EPAC_CLOCK_CRYSTAL;   /* the nominal status */
    d->port = d->port_reported;
    (void)epac_hal_motor_enable(false);   /* a known state: off until Enable */

    /* the stored settings replace the defaults, all or nothing */
    (void)epac_drive_param_load(d, &d->store_boot);
    if (d->store_boot.result != EPAC_STORE_NO_STORE) {
        epac_protocol_queue_store_response(d, EPAC_STORE_OP_BOOT, &d->store_boot);
    }
    return EPAC_OK;
}

/* Put settings s (validated) in force while disabled: the compensator is
 * rebuilt (estimates reset, as at every Enable) unless only drive settings
 * changed, which apply at once. */
static epac_status_t put_in_force(epac_drive_t *d, const epac_settings_t *s, bool comp_changed,
                                  epac_param_id_t *bad_param)
{
    if (comp_changed) {
        const epac_status_t st = epac_app_init(&d->app, &s->comp, bad_param);
        if (st != EPAC_OK) {
            return st;
        }
    }
    d->dcfg = s->drive;
    d->telemetry_decim = telemetry_decimation(&d->dcfg, d->app.cfg.dt_s);
    return EPAC_OK;
}

/* The one place the state changes: the application and the power stage
 * follow it, so that state == OPERATION_ENABLED exactly when the
 * application drives.  Entering: the estimator is reset (0 N until the
 * first control output) and the stage switched on; leaving: 0 N first,
 * then the stage off.  Returns false when the stage refused to switch on
 * (the caller then faults the drive). */
static bool set_state(epac_drive_t *d, epac_drive_state_t s)
{
    const bool was_enabled = d->state == EPAC_STATE_OPERATION_ENABLED;
    const bool enabled = s == EPAC_STATE_OPERATION_ENABLED;
    if (s != d->state) {
        d->state_changed = true;   /* reported by a heartbeat in this tick */
    }
    d->state = s;
    epac_app_enable(&d->app, enabled);   /* 0 N at once otherwise */
    return enabled == was_enabled || epac_hal_motor_enable(enabled) == EPAC_OK || !enabled;
}

static void enter_fault(epac_drive_t *d, epac_fault_t fault)
{
    if (d->state == EPAC_STATE_FAULT || d->state == EPAC_STATE_QUICK_STOP_ACTIVE) {
        return;   /* the first cause stays */
    }
    d->fault = fault;
    (void)set_state(d, EPAC_STATE_FAULT);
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
            return EPAC_ERR_STATE;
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
            (void)set_state(d, EPAC_STATE_SWITCH_ON_DISABLED);
        }
        return (d->state == EPAC_STATE_SWITCH_ON_DISABLED) ? EPAC_OK : EPAC_ERR_STATE;
    case EPAC_DRIVE_CMD_CLEAR_FAULT:
        if (d->state == EPAC_STATE_FAULT || d->state == EPAC_STATE_QUICK_STOP_ACTIVE) {
            d->fault = EPAC_FAULT_NONE;
            (void)set_state(d, EPAC_STATE_SWITCH_ON_DISABLED);
        }
        return (d->state == EPAC_STATE_SWITCH_ON_DISABLED) ? EPAC_OK : EPAC_ERR_STATE;
    case EPAC_DRIVE_CMD_EMERGENCY_STOP:
        (void)set_state(d, EPAC_STATE_QUICK_STOP_ACTIVE);   /* latched until ClearFault */
        return EPAC_OK;
    }
    return EPAC_ERR_RANGE;
}

epac_status_t epac_drive_set_velocity(epac_drive_t *d, float vd_m_per_s, float vd_dot_m_per_s2)
{
    EPAC_ASSERT(d != NULL);
    const epac_status_t st = epac_app_set_setpoint(&d->app, vd_m_per_s, vd_dot_m_per_s2);
    if (st == EPAC_OK) {
        d->last_setvel_us = epac_hal_time_us();   /* the only call that feeds the watchdog */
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

epac_status_t epac_drive_param_write(epac_drive_t *d, epac_param_id_t id, float value,
                                     epac_param_id_t *bad_param)
{
    EPAC_ASSERT(d != NULL);
    if (bad_param != NULL) {
        *bad_param = id;
    }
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
    /* the same checks as at init, on a copy: nothing changes unless all pass */
    epac_settings_t *s = &d->scratch;
    epac_drive_settings(d, s);
    epac_status_t st = epac_settings_set(s, id, value);
    if (st == EPAC_OK) {
        st = epac_settings_validate(s, bad_param);
    }
    if (st != EPAC_OK) {
        return st;
    }
    /* disabled, so the rebuild is safe: it applies at once, and an Enable
     * that follows in the same tick enables the new compensator */
    st = put_in_force(d, s, (info->flags & EPAC_PF_DRIVE) == 0u, bad_param);
    if (st != EPAC_OK) {
        /* the port's force limit is one the application cannot use
         * (EPAC_ERR_PORT): refused, and the rebuild, all or nothing, left
         * everything as it was */
        return st;
    }
    d->counters.param_writes++;
    return EPAC_OK;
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
    if (d->state != EPAC_STATE_SWITCH_ON_DISABLED) {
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

void epac_drive_status(const epac_drive_t *d, epac_drive_status_t *st)
{
    EPAC_ASSERT(d != NULL && st != NULL);
    const epac_comp_out_f32_t *o = &d->app.comp.out;
    st->state = d->state;
    st->fault = d->fault;
    st->tick_count = d->tick_count;
    st->v_m_per_s = d->app.v_meas_m_per_s;
    st->vd_m_per_s = d->app.vd_used_m_per_s;
    st->vd_dot_m_per_s2 = d->app.vd_dot_m_per_s2;
    st->u_n = d->app.u_n;
    st->vhat_m_per_s = o->vhat_m_per_s;
    st->zhat_m = o->zhat_m;
    st->alpha_hat = o->alpha_hat;
    st->e_o_m_per_s = o->e_o_m_per_s;
    st->saturated = o->saturated;
    st->drive = d->counters;
    st->rx = d->proto.counters;
    st->tx_pushed = d->txq.pushed;
    st->tx_sent = d->txq.sent;
    st->tx_overflow = d->txq.overflow;
    st->app = d->app.counters;
    st->comp = d->app.comp.counters;
    st->adapt_frozen = d->app.comp.adapt.frozen_count;
    st->port = d->port;
    st->store_boot = d->store_boot;
    st->store_bad = d->store_bad;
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
}

/* Map the control tick's status to the drive's faults (enabled only). */
static void check_tick(epac_drive_t *d, epac_status_t st, uint32_t frozen_before)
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
    if (d->app.comp.out.saturated) {
        d->proto.hb_flags |= EPAC_HBF_SATURATED;
    }
    if (d->app.comp.adapt.frozen_count != frozen_before) {
        d->proto.hb_flags |= EPAC_HBF_ADAPT_FROZEN;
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

/* Poll the port; raise the heartbeat's port alarm when it is in trouble now
 * (bus-off, error passive, a fallback clock) or lost something since the
 * last report (bus-off entries, received frames, control periods). */
static void poll_port(epac_drive_t *d)
{
    epac_port_status_t *p = &d->port;
    epac_hal_port_status(p);
    const epac_port_status_t *r = &d->port_reported;
    if (p->can_bus_off || p->can_error_passive || p->clock != EPAC_CLOCK_CRYSTAL ||
        p->can_bus_off_count != r->can_bus_off_count ||
        p->can_rx_overflow != r->can_rx_overflow || p->tick_overruns != r->tick_overruns) {
        d->proto.hb_flags |= EPAC_HBF_PORT_ALARM;
    }
}

epac_status_t epac_drive_tick(epac_drive_t *d)
{
    EPAC_ASSERT(d != NULL);
    d->tick_count++;

    epac_can_frame_t f;
    for (unsigned n = 0; n < EPAC_RX_MAX_PER_TICK; n++) {
        if (epac_hal_can_receive(&f) != EPAC_OK) {
            break;
        }
        epac_protocol_receive(d, &f);
    }
    /* the tick's time, read after its frames: every stamp they took
     * (SetVelocity, Enable) lies before it, however the clock ran */
    d->now_us = epac_hal_time_us();

    if (d->state == EPAC_STATE_OPERATION_ENABLED && d->dcfg.watchdog_ms > 0u &&
        period_over(d, elapsed_us(d->now_us, d->last_setvel_us), d->dcfg.watchdog_ms * 1000u)) {
        d->counters.watchdog_trips++;
        enter_fault(d, EPAC_FAULT_WATCHDOG);
    }

    const uint32_t frozen_before = d->app.comp.adapt.frozen_count;
    const epac_status_t st = epac_app_tick(&d->app);   /* 0 N unless enabled */
    if (d->state == EPAC_STATE_OPERATION_ENABLED) {
        check_tick(d, st, frozen_before);
    }

    const bool telemetry = d->telemetry_decim > 0u &&
                           ((d->tick_count - 1u) % d->telemetry_decim) == 0u;
    /* periodic, and at once on every change of state, so that a log shows
     * each state's stretch to the tick */
    const bool heartbeat = !d->heartbeat_sent || d->state_changed ||
        period_over(d, elapsed_us(d->now_us, d->last_heartbeat_us), d->dcfg.heartbeat_ms * 1000u);
    /* samples on ticks 0, decim, 2 decim, ...: in step with the drive's t = 0 */
    if (telemetry) {
        d->counters.telemetry_samples++;
        epac_protocol_queue_telemetry(d);
    }
    if (heartbeat) {
        poll_port(d);
        d->counters.heartbeats++;
        epac_protocol_queue_heartbeat(d);
        if (!port_status_equal(&d->port, &d->port_reported)) {
            /* the PortStatus follows its heartbeat when anything changed */
            d->port_reported = d->port;
            d->counters.port_reports++;
            epac_protocol_queue_port_status(d, &d->port);
        }
        d->heartbeat_sent = true;
        d->state_changed = false;
        d->last_heartbeat_us = d->now_us;
    }
    (void)epac_txq_flush(&d->txq);
    return st;
}
