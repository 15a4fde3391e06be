/*
 * epac_drive.c - the CAN drive: protocol, state machine, watchdog, queues
 * (see epac_drive.h).  Packing and unpacking use the C codec that cantools
 * generates from firmware/protocol/epac.dbc at build time (epac_can.h).
 */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "epac/epac_config.h"
#include "epac/epac_drive.h"
#include "epac_can.h"

#define FW_MAJOR 0u
#define FW_MINOR 3u
#define FW_PATCH 0u
#define PROTOCOL_VERSION 1u
#define DEVICE_TYPE 0x4550u

/* Heartbeat flag bits (signal order of the DBC, from bit 16). */
#define HBF_RX_REJECTED 0x01u
#define HBF_TX_OVERFLOW 0x02u
#define HBF_SATURATED 0x04u
#define HBF_ADAPT_FROZEN 0x08u
#define HBF_PARAM_REFUSED 0x20u

#define WATCHDOG_MS_MAX 60000u
#define HEARTBEAT_MS_MIN 10u
#define HEARTBEAT_MS_MAX 10000u

void epac_drive_config_default(epac_drive_config_t *dcfg)
{
    EPAC_ASSERT(dcfg != NULL);
    dcfg->node_id = 1u;
    dcfg->watchdog_ms = 100u;
    dcfg->heartbeat_ms = 100u;
    dcfg->telemetry_hz = 100.0f;
}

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
    case EPAC_FAULT_NONE:     return "None";
    case EPAC_FAULT_WATCHDOG: return "Watchdog";
    case EPAC_FAULT_SENSOR:   return "Sensor";
    case EPAC_FAULT_ACTUATOR: return "Actuator";
    case EPAC_FAULT_DIVERGED: return "Diverged";
    case EPAC_FAULT_CONFIG:   return "Config";
    }
    return "?";
}

static bool drive_config_ok(const epac_drive_config_t *dc, float dt_s)
{
    return dc->node_id >= 1u && dc->node_id <= 62u &&
           dc->watchdog_ms <= WATCHDOG_MS_MAX &&
           dc->heartbeat_ms >= HEARTBEAT_MS_MIN && dc->heartbeat_ms <= HEARTBEAT_MS_MAX &&
           isfinite(dc->telemetry_hz) && dc->telemetry_hz >= 0.0f &&
           dc->telemetry_hz * dt_s <= 1.0f + 1e-6f;
}

/* Control ticks per telemetry sample: the nearest whole number, >= 1. */
static uint32_t telemetry_decimation(const epac_drive_config_t *dc, float dt_s)
{
    if (dc->telemetry_hz <= 0.0f) {
        return 0u;
    }
    const float ticks = 1.0f / (dc->telemetry_hz * dt_s);
    const float r = roundf(ticks);
    return (r < 1.0f) ? 1u : (uint32_t)r;
}

epac_status_t epac_drive_init(epac_drive_t *d, const epac_config_f32_t *cfg,
                              const epac_drive_config_t *dcfg,
                              epac_param_id_t *bad_param)
{
    EPAC_ASSERT(d != NULL && cfg != NULL && dcfg != NULL);
    memset(d, 0, sizeof(*d));
    epac_status_t st = epac_config_validate_f32(cfg, bad_param);
    if (st != EPAC_OK) {
        return st;
    }
    if (!drive_config_ok(dcfg, cfg->dt_s)) {
        if (bad_param != NULL) {
            *bad_param = EPAC_PARAM_NONE;
        }
        return EPAC_ERR_RANGE;
    }
    d->cfg = *cfg;
    d->dcfg = *dcfg;
    st = epac_app_init(&d->app, &d->cfg, bad_param);
    if (st != EPAC_OK) {
        return st;
    }
    d->state = EPAC_STATE_SWITCH_ON_DISABLED;
    d->fault = EPAC_FAULT_NONE;
    d->telemetry_decim = telemetry_decimation(&d->dcfg, d->cfg.dt_s);
    return EPAC_OK;
}

/* ---- transmit queue ------------------------------------------------------ */

static void txq_push(epac_drive_t *d, epac_txq_t *q, const epac_can_frame_t *f)
{
    if (q->count >= EPAC_TXQ_LEN) {
        d->counters.tx_overflow++;
        d->flags_since_hb |= HBF_TX_OVERFLOW;
        return;
    }
    q->frame[(q->head + q->count) % EPAC_TXQ_LEN] = *f;
    q->count++;
}

/* Send from q until it is empty or the HAL is busy; false when busy. */
static bool txq_flush(epac_drive_t *d, epac_txq_t *q)
{
    while (q->count > 0u) {
        if (epac_hal_can_send(&q->frame[q->head]) != EPAC_OK) {
            return false;
        }
        d->counters.tx_frames++;
        q->head = (uint8_t)((q->head + 1u) % EPAC_TXQ_LEN);
        q->count--;
    }
    return true;
}

static epac_can_frame_t frame_for(const epac_drive_t *d, unsigned cmd, uint8_t dlc)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = EPAC_CAN_ID(d->dcfg.node_id, cmd);
    f.dlc = dlc;
    return f;
}

/* ---- parameters ------------------------------------------------------------ */

static epac_param_status_t param_read(const epac_drive_t *d, uint8_t id, float *value)
{
    switch (id) {
    case EPAC_DPARAM_WATCHDOG_MS:  *value = (float)d->dcfg.watchdog_ms; return EPAC_PSTATUS_OK;
    case EPAC_DPARAM_TELEMETRY_HZ: *value = d->dcfg.telemetry_hz; return EPAC_PSTATUS_OK;
    case EPAC_DPARAM_HEARTBEAT_MS: *value = (float)d->dcfg.heartbeat_ms; return EPAC_PSTATUS_OK;
    default:
        break;
    }
    if (epac_param_get_f32(&d->cfg, (epac_param_id_t)id, value) != EPAC_OK) {
        *value = 0.0f;
        return EPAC_PSTATUS_UNKNOWN_ID;
    }
    return EPAC_PSTATUS_OK;
}

/* A whole number of milliseconds in [lo, hi]? */
static bool ms_value(float v, uint32_t lo, uint32_t hi, uint32_t *out)
{
    if (!(v >= (float)lo && v <= (float)hi) || v != floorf(v)) {
        return false;
    }
    *out = (uint32_t)v;
    return true;
}

static epac_param_status_t param_write(epac_drive_t *d, uint8_t id, float value)
{
    const bool known = (id == EPAC_DPARAM_WATCHDOG_MS || id == EPAC_DPARAM_TELEMETRY_HZ ||
                        id == EPAC_DPARAM_HEARTBEAT_MS ||
                        epac_param_info((epac_param_id_t)id) != NULL);
    if (!known) {
        return EPAC_PSTATUS_UNKNOWN_ID;
    }
    if (id == (uint8_t)EPAC_PARAM_DT) {
        return EPAC_PSTATUS_READ_ONLY;   /* the period is the port's timer */
    }
    if (d->state != EPAC_STATE_SWITCH_ON_DISABLED) {
        return EPAC_PSTATUS_REFUSED_IN_STATE;
    }
    if (!isfinite(value)) {
        return EPAC_PSTATUS_OUT_OF_RANGE;
    }
    epac_drive_config_t dc = d->dcfg;
    uint32_t ms = 0u;
    switch (id) {
    case EPAC_DPARAM_WATCHDOG_MS:
        if (!ms_value(value, 0u, WATCHDOG_MS_MAX, &ms)) {
            return EPAC_PSTATUS_OUT_OF_RANGE;
        }
        dc.watchdog_ms = ms;
        break;
    case EPAC_DPARAM_HEARTBEAT_MS:
        if (!ms_value(value, HEARTBEAT_MS_MIN, HEARTBEAT_MS_MAX, &ms)) {
            return EPAC_PSTATUS_OUT_OF_RANGE;
        }
        dc.heartbeat_ms = ms;
        break;
    case EPAC_DPARAM_TELEMETRY_HZ:
        dc.telemetry_hz = value;
        break;
    default: {
        /* a compensator parameter: the same validation as at init, on a copy */
        epac_config_f32_t c = d->cfg;
        if (epac_param_set_f32(&c, (epac_param_id_t)id, value) != EPAC_OK ||
            epac_config_validate_f32(&c, NULL) != EPAC_OK) {
            return EPAC_PSTATUS_OUT_OF_RANGE;
        }
        d->cfg = c;
        d->reinit_pending = true;   /* applied at the tick boundary */
        d->counters.param_writes++;
        return EPAC_PSTATUS_OK;
    }
    }
    if (!drive_config_ok(&dc, d->cfg.dt_s)) {
        return EPAC_PSTATUS_OUT_OF_RANGE;
    }
    d->dcfg = dc;
    d->telemetry_decim = telemetry_decimation(&d->dcfg, d->cfg.dt_s);
    d->counters.param_writes++;
    return EPAC_PSTATUS_OK;
}

static void send_param_response(epac_drive_t *d, uint8_t id, epac_param_status_t status,
                                uint8_t op)
{
    struct epac_can_param_response_t msg;
    (void)epac_can_param_response_init(&msg);
    float value = 0.0f;
    (void)param_read(d, id, &value);
    msg.param_id = id;
    msg.status = (uint8_t)status;
    msg.op = op;
    msg.value = value;
    epac_can_frame_t f = frame_for(d, EPAC_CMD_PARAM_RESPONSE, 8u);
    (void)epac_can_param_response_pack(f.data, &msg, sizeof(f.data));
    txq_push(d, &d->txq_high, &f);
    if (status != EPAC_PSTATUS_OK) {
        d->flags_since_hb |= HBF_PARAM_REFUSED;
    }
}

static void send_version(epac_drive_t *d)
{
    struct epac_can_version_t msg;
    (void)epac_can_version_init(&msg);
    msg.fw_major = FW_MAJOR;
    msg.fw_minor = FW_MINOR;
    msg.fw_patch = FW_PATCH;
    msg.protocol_version = PROTOCOL_VERSION;
    msg.node_id = d->dcfg.node_id;
    msg.numeric = 0u;   /* float32 */
    msg.device_type = DEVICE_TYPE;
    epac_can_frame_t f = frame_for(d, EPAC_CMD_VERSION, 8u);
    (void)epac_can_version_pack(f.data, &msg, sizeof(f.data));
    txq_push(d, &d->txq_high, &f);
}

/* ---- state machine ------------------------------------------------------------ */

static void enter_fault(epac_drive_t *d, epac_fault_t fault)
{
    if (d->state == EPAC_STATE_FAULT || d->state == EPAC_STATE_QUICK_STOP_ACTIVE) {
        return;   /* the first cause stays */
    }
    d->state = EPAC_STATE_FAULT;
    d->fault = fault;
    epac_app_enable(&d->app, false);   /* 0 N at once */
}

/* Handle a Command value; false when refused in this state or unknown. */
static bool handle_command(epac_drive_t *d, uint8_t command, bool *unknown)
{
    *unknown = false;
    switch (command) {
    case EPAC_CAN_COMMAND_COMMAND_ENABLE_CHOICE:
        if (d->state == EPAC_STATE_OPERATION_ENABLED) {
            return true;
        }
        if (d->state != EPAC_STATE_SWITCH_ON_DISABLED) {
            return false;
        }
        d->state = EPAC_STATE_OPERATION_ENABLED;
        d->last_setvel_us = d->now_us;     /* the watchdog starts now */
        d->sensor_fault_run = 0u;
        epac_app_enable(&d->app, true);
        return true;
    case EPAC_CAN_COMMAND_COMMAND_DISABLE_CHOICE:
        if (d->state == EPAC_STATE_OPERATION_ENABLED) {
            d->state = EPAC_STATE_SWITCH_ON_DISABLED;
            epac_app_enable(&d->app, false);
        }
        return d->state == EPAC_STATE_SWITCH_ON_DISABLED;
    case EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE:
        if (d->state == EPAC_STATE_FAULT || d->state == EPAC_STATE_QUICK_STOP_ACTIVE) {
            d->state = EPAC_STATE_SWITCH_ON_DISABLED;
            d->fault = EPAC_FAULT_NONE;
        }
        return d->state == EPAC_STATE_SWITCH_ON_DISABLED;
    case EPAC_CAN_COMMAND_COMMAND_EMERGENCY_STOP_CHOICE:
        d->state = EPAC_STATE_QUICK_STOP_ACTIVE;   /* latched until ClearFault */
        epac_app_enable(&d->app, false);
        return true;
    default:
        *unknown = true;
        return false;
    }
}

typedef enum { RX_OK, RX_DLC, RX_UNKNOWN, RX_NOT_FINITE, RX_RANGE, RX_STATE } rx_result_t;

static rx_result_t handle_frame(epac_drive_t *d, const epac_can_frame_t *f, unsigned cmd,
                                bool broadcast)
{
    if ((f->flags & EPAC_CAN_FLAG_RTR) != 0u) {
        return RX_UNKNOWN;
    }
    if (broadcast && cmd != EPAC_CMD_COMMAND) {
        return RX_UNKNOWN;   /* only the Command may be broadcast */
    }
    bool unknown = false;
    switch (cmd) {
    case EPAC_CMD_COMMAND: {
        if (f->dlc != EPAC_CAN_COMMAND_LENGTH) {
            return RX_DLC;
        }
        struct epac_can_command_t msg;
        (void)epac_can_command_unpack(&msg, f->data, f->dlc);
        if (!handle_command(d, msg.command, &unknown)) {
            return unknown ? RX_UNKNOWN : RX_STATE;
        }
        return RX_OK;
    }
    case EPAC_CMD_SET_VELOCITY: {
        if (f->dlc != EPAC_CAN_SET_VELOCITY_LENGTH) {
            return RX_DLC;
        }
        struct epac_can_set_velocity_t msg;
        (void)epac_can_set_velocity_unpack(&msg, f->data, f->dlc);
        if (!isfinite(msg.vd) || !isfinite(msg.vd_dot)) {
            return RX_NOT_FINITE;
        }
        if (!epac_can_set_velocity_vd_is_in_range(msg.vd) ||
            !epac_can_set_velocity_vd_dot_is_in_range(msg.vd_dot)) {
            return RX_RANGE;
        }
        if (epac_app_set_setpoint(&d->app, msg.vd, msg.vd_dot) != EPAC_OK) {
            return RX_NOT_FINITE;
        }
        d->last_setvel_us = d->now_us;   /* the only frame that feeds the watchdog */
        return RX_OK;
    }
    case EPAC_CMD_PARAM_READ: {
        if (f->dlc != EPAC_CAN_PARAM_READ_LENGTH) {
            return RX_DLC;
        }
        struct epac_can_param_read_t msg;
        (void)epac_can_param_read_unpack(&msg, f->data, f->dlc);
        float value = 0.0f;
        const epac_param_status_t st = param_read(d, msg.param_id, &value);
        send_param_response(d, msg.param_id, st, EPAC_CAN_PARAM_RESPONSE_OP_READ_CHOICE);
        return (st == EPAC_PSTATUS_OK) ? RX_OK : RX_UNKNOWN;
    }
    case EPAC_CMD_PARAM_WRITE: {
        if (f->dlc != EPAC_CAN_PARAM_WRITE_LENGTH) {
            return RX_DLC;
        }
        struct epac_can_param_write_t msg;
        (void)epac_can_param_write_unpack(&msg, f->data, f->dlc);
        const epac_param_status_t st = param_write(d, msg.param_id, msg.value);
        send_param_response(d, msg.param_id, st, EPAC_CAN_PARAM_RESPONSE_OP_WRITE_CHOICE);
        switch (st) {
        case EPAC_PSTATUS_OK:               return RX_OK;
        case EPAC_PSTATUS_UNKNOWN_ID:       return RX_UNKNOWN;
        case EPAC_PSTATUS_REFUSED_IN_STATE: return RX_STATE;
        case EPAC_PSTATUS_READ_ONLY:        return RX_STATE;
        case EPAC_PSTATUS_OUT_OF_RANGE:     break;
        }
        return isfinite(msg.value) ? RX_RANGE : RX_NOT_FINITE;
    }
    case EPAC_CMD_VERSION_QUERY:
        if (f->dlc != EPAC_CAN_VERSION_QUERY_LENGTH) {
            return RX_DLC;
        }
        send_version(d);
        return RX_OK;
    default:
        /* our own transmit ids (an id clash on the bus) and unused cmd ids */
        return RX_UNKNOWN;
    }
}

static void receive_frames(epac_drive_t *d)
{
    epac_can_frame_t f;
    for (unsigned n = 0; n < EPAC_RX_MAX_PER_TICK; n++) {
        if (epac_hal_can_receive(&f) != EPAC_OK) {
            break;
        }
        d->counters.rx_frames++;
        if ((f.flags & EPAC_CAN_FLAG_ERR) != 0u) {
            d->counters.rx_error_frames++;
            continue;
        }
        const unsigned node = (unsigned)(f.id >> 5);
        const unsigned cmd = (unsigned)(f.id & 0x1Fu);
        const bool ours = node == d->dcfg.node_id;
        const bool broadcast = node == EPAC_NODE_BROADCAST;
        if ((f.flags & EPAC_CAN_FLAG_EXT) != 0u || f.id > 0x7FFu || (!ours && !broadcast)) {
            d->counters.rx_ignored++;   /* another node's traffic, or not our id space */
            continue;
        }
        const rx_result_t r = (f.dlc > 8u) ? RX_DLC : handle_frame(d, &f, cmd, broadcast);
        if (r == RX_OK) {
            d->counters.rx_accepted++;
            continue;
        }
        d->counters.rx_rejected++;
        d->flags_since_hb |= HBF_RX_REJECTED;
        switch (r) {
        case RX_DLC:        d->counters.rej_dlc++; break;
        case RX_UNKNOWN:    d->counters.rej_unknown++; break;
        case RX_NOT_FINITE: d->counters.rej_not_finite++; break;
        case RX_RANGE:      d->counters.rej_range++; break;
        case RX_STATE:      d->counters.rej_state++; break;
        case RX_OK:         break;
        }
    }
}

/* ---- periodic frames ----------------------------------------------------------- */

static float clampf(float v, float lo, float hi)
{
    return (v < lo) ? lo : ((v > hi) ? hi : v);
}

static void queue_telemetry(epac_drive_t *d)
{
    const epac_comp_out_f32_t *o = &d->app.comp.out;
    const bool enabled = d->state == EPAC_STATE_OPERATION_ENABLED;
    const uint8_t seq = d->telemetry_seq++;
    d->counters.telemetry_samples++;

    struct epac_can_telemetry_a_t a;
    (void)epac_can_telemetry_a_init(&a);
    a.seq = seq;
    a.v = d->app.v_meas_m_per_s;
    a.vd = epac_can_telemetry_a_vd_encode(clampf(d->app.vd_used_m_per_s, -83.886f, 83.886f));
    epac_can_frame_t f = frame_for(d, EPAC_CMD_TELEMETRY_A, 8u);
    (void)epac_can_telemetry_a_pack(f.data, &a, sizeof(f.data));
    txq_push(d, &d->txq_low, &f);

    struct epac_can_telemetry_b_t b;
    (void)epac_can_telemetry_b_init(&b);
    b.seq = seq;
    b.u = enabled ? o->u_n : 0.0f;
    b.alpha_hat = epac_can_telemetry_b_alpha_hat_encode(clampf(o->alpha_hat, -8.3886f, 8.3886f));
    f = frame_for(d, EPAC_CMD_TELEMETRY_B, 8u);
    (void)epac_can_telemetry_b_pack(f.data, &b, sizeof(f.data));
    txq_push(d, &d->txq_low, &f);

    struct epac_can_telemetry_c_t c;
    (void)epac_can_telemetry_c_init(&c);
    c.seq = seq;
    c.z_hat = o->zhat_m;
    c.eo = epac_can_telemetry_c_eo_encode(clampf(o->e_o_m_per_s, -83.886f, 83.886f));
    f = frame_for(d, EPAC_CMD_TELEMETRY_C, 8u);
    (void)epac_can_telemetry_c_pack(f.data, &c, sizeof(f.data));
    txq_push(d, &d->txq_low, &f);
}

static void queue_heartbeat(epac_drive_t *d)
{
    struct epac_can_heartbeat_t hb;
    (void)epac_can_heartbeat_init(&hb);
    hb.state = (uint8_t)d->state;
    hb.fault_code = (uint8_t)d->fault;
    hb.flag_rx_rejected = (d->flags_since_hb & HBF_RX_REJECTED) ? 1u : 0u;
    hb.flag_tx_overflow = (d->flags_since_hb & HBF_TX_OVERFLOW) ? 1u : 0u;
    hb.flag_saturated = (d->flags_since_hb & HBF_SATURATED) ? 1u : 0u;
    hb.flag_adapt_frozen = (d->flags_since_hb & HBF_ADAPT_FROZEN) ? 1u : 0u;
    hb.flag_watchdog_on = (d->dcfg.watchdog_ms > 0u) ? 1u : 0u;
    hb.flag_param_refused = (d->flags_since_hb & HBF_PARAM_REFUSED) ? 1u : 0u;
    hb.counter = d->heartbeat_counter++;
    hb.rx_error_count = (uint16_t)((d->counters.rx_rejected > 0xFFFFu) ? 0xFFFFu
                                                                       : d->counters.rx_rejected);
    hb.tx_overflow_count = (uint16_t)((d->counters.tx_overflow > 0xFFFFu) ? 0xFFFFu
                                                                          : d->counters.tx_overflow);
    epac_can_frame_t f = frame_for(d, EPAC_CMD_HEARTBEAT, 8u);
    (void)epac_can_heartbeat_pack(f.data, &hb, sizeof(f.data));
    txq_push(d, &d->txq_high, &f);
    d->flags_since_hb = 0u;
}

/* ---- the tick ---------------------------------------------------------------------- */

epac_status_t epac_drive_tick(epac_drive_t *d)
{
    EPAC_ASSERT(d != NULL);
    d->now_us = epac_hal_time_us();
    d->tick_count++;

    receive_frames(d);

    if (d->reinit_pending) {
        d->reinit_pending = false;
        if (epac_app_init(&d->app, &d->cfg, NULL) != EPAC_OK) {
            enter_fault(d, EPAC_FAULT_CONFIG);   /* validated before: unreachable */
        }
    }

    if (d->state == EPAC_STATE_OPERATION_ENABLED && d->dcfg.watchdog_ms > 0u &&
        (uint32_t)(d->now_us - d->last_setvel_us) >= d->dcfg.watchdog_ms * 1000u) {
        d->counters.watchdog_trips++;
        enter_fault(d, EPAC_FAULT_WATCHDOG);
    }

    const uint32_t frozen_before = d->app.comp.adapt.frozen_count;
    const epac_status_t st = epac_app_tick(&d->app);   /* 0 N unless enabled */
    if (d->state == EPAC_STATE_OPERATION_ENABLED) {
        if (st == EPAC_ERR_SENSOR) {
            if (++d->sensor_fault_run >= EPAC_SENSOR_FAULT_TICKS) {
                enter_fault(d, EPAC_FAULT_SENSOR);
            }
        } else {
            d->sensor_fault_run = 0u;
        }
        if (st == EPAC_ERR_ACTUATOR) {
            enter_fault(d, EPAC_FAULT_ACTUATOR);
        } else if (st == EPAC_ERR_DIVERGED || st == EPAC_ERR_STATE) {
            enter_fault(d, EPAC_FAULT_DIVERGED);
        }
        if (d->app.comp.out.saturated) {
            d->flags_since_hb |= HBF_SATURATED;
        }
        if (d->app.comp.adapt.frozen_count != frozen_before) {
            d->flags_since_hb |= HBF_ADAPT_FROZEN;
        }
    }

    /* samples on ticks 0, decim, 2 decim, ...: in step with the drive's t = 0 */
    if (d->telemetry_decim > 0u && ((d->tick_count - 1u) % d->telemetry_decim) == 0u) {
        queue_telemetry(d);
    }
    if (!d->heartbeat_sent ||
        (uint32_t)(d->now_us - d->last_heartbeat_us) >= d->dcfg.heartbeat_ms * 1000u) {
        queue_heartbeat(d);
        d->heartbeat_sent = true;
        d->last_heartbeat_us = d->now_us;
    }

    if (txq_flush(d, &d->txq_high)) {
        (void)txq_flush(d, &d->txq_low);
    }
    return st;
}
