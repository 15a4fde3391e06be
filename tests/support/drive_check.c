/*
 * drive_check.c - the drive's invariants (see drive_check.h).
 */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "drive_check.h"
#include "epac_can.h"
#include "fake_hal.h"

void drive_check_init(drive_check_t *c)
{
    c->have_prev = false;
    c->prev_state = EPAC_STATE_SWITCH_ON_DISABLED;
    c->prev_fault = EPAC_FAULT_NONE;
    c->injected = 0u;
    c->tx_unlimited = true;
    c->hb_sent_base = fake_hal.can_tx_by_cmd[EPAC_CMD_HEARTBEAT];
    c->prev_overspeed = 0u;
}

const char *drive_check_tick(drive_check_t *c, const epac_node_t *n, bool clear_fault_seen,
                             bool estop_seen)
{
    const epac_drive_t *d = &n->drive;
    epac_drive_status_t st;
    epac_node_status(n, &st);
    const bool enabled = d->state == EPAC_STATE_OPERATION_ENABLED ||
                         d->state == EPAC_STATE_STOPPING;
    if ((unsigned)d->state > (unsigned)EPAC_STATE_STOPPING || st.state != d->state) {
        return "state is not one of the five, or the snapshot disagrees";
    }
    if (enabled != d->app.enabled) {
        return "state and application disagree (OperationEnabled/Stopping <=> app enabled)";
    }
    if (fake_hal.motor_enabled != enabled) {
        return "the power stage does not follow the state (on <=> OperationEnabled/Stopping)";
    }
    if (fake_hal.board_while_enabled) {
        return "the board settings changed with the power stage on";
    }
    if (d->state == EPAC_STATE_STOPPING &&
        !(d->stop_target == EPAC_STATE_SWITCH_ON_DISABLED ||
          d->stop_target == EPAC_STATE_QUICK_STOP_ACTIVE || d->stop_target == EPAC_STATE_FAULT)) {
        return "a stop toward no state a stop ends in";
    }
    if (d->state == EPAC_STATE_STOPPING && !d->app.sp.ramp) {
        return "stopping without a stop ramp";
    }
    const float vm = d->app.cfg.v_max_m_per_s;
    if (vm > 0.0f && !(fabsf(d->app.vd_used_m_per_s) <= vm)) {
        return "the set-point in use beyond v_max";
    }
    const float am = d->dcfg.a_max_m_per_s2;
    if (am > 0.0f && !d->app.sp.ramp && !(fabsf(d->app.vd_dot_used_m_per_s2) <= am * 1.0001f)) {
        return "the set-point's acceleration beyond a_max";
    }
    if (fake_hal.store_written_enabled) {
        return "the parameter store was written with the power stage on";
    }
    if (!isfinite(fake_hal.last_cmd_n)) {
        return "force not finite";
    }
    if (!enabled && fake_hal.last_cmd_n != 0.0f) {
        return "force not 0 N outside OperationEnabled";
    }
    if (fake_hal.force_calls > 0u && st.u_n != fake_hal.last_cmd_n) {
        return "the snapshot's force is not the force commanded";
    }
    const epac_proto_counters_t *r = &st.rx;
    if (r->rx_frames != r->rx_accepted + r->rx_rejected + r->rx_ignored + r->rx_error_frames) {
        return "rx counters do not add up";
    }
    if (r->rx_rejected != r->rej_dlc + r->rej_unknown + r->rej_not_finite + r->rej_range +
                              r->rej_state) {
        return "rejection reasons do not add up";
    }
    if (c->injected != r->rx_frames + fake_hal.can_rx_count) {
        return "an injected frame was neither taken nor is it waiting";
    }
    if (st.tx_pushed != st.tx_sent + epac_txq_pending(&n->txq, EPAC_TXQ_STATUS) +
                            epac_txq_pending(&n->txq, EPAC_TXQ_HIGH) +
                            epac_txq_pending(&n->txq, EPAC_TXQ_LOW)) {
        return "tx counters do not add up";
    }
    if (st.tx_sent != fake_hal.can_tx_count) {
        return "frames counted as sent differ from those the HAL took";
    }
    if (d->state == EPAC_STATE_OPERATION_ENABLED && d->dcfg.watchdog_ms > 0u &&
        (uint32_t)(d->now_us - d->last_setvel_us) >= d->dcfg.watchdog_ms * 1000u) {
        return "enabled although the watchdog period passed without a SetVelocity";
    }
    if (!d->heartbeat_sent ||
        (uint32_t)(d->now_us - d->last_heartbeat_us) >= d->dcfg.heartbeat_ms * 1000u) {
        return "heartbeat late";
    }
    if (fake_hal.can_tx_budget >= 0 || fake_hal.can_tx_refuse > 0u) {
        c->tx_unlimited = false;
    }
    if (c->tx_unlimited &&
        fake_hal.can_tx_by_cmd[EPAC_CMD_HEARTBEAT] - c->hb_sent_base != d->counters.heartbeats) {
        return "a heartbeat queued in this tick did not go out (displaced)";
    }
    /* an EmergencyStop in this tick, or a stop toward QuickStop that one began */
    const bool estop_ok = estop_seen || (c->prev_state == EPAC_STATE_STOPPING &&
                                         c->prev_target == EPAC_STATE_QUICK_STOP_ACTIVE);
    if (c->have_prev && c->prev_state != d->state && d->state == EPAC_STATE_QUICK_STOP_ACTIVE &&
        !estop_ok) {
        return "entered QuickStop without an EmergencyStop";
    }
    if (c->have_prev && c->prev_state == EPAC_STATE_STOPPING && d->state == EPAC_STATE_STOPPING &&
        c->prev_target == EPAC_STATE_QUICK_STOP_ACTIVE &&
        d->stop_target == EPAC_STATE_SWITCH_ON_DISABLED) {
        return "a stop toward QuickStop turned into a Disable";
    }
    if (c->have_prev && c->prev_state != d->state) {
        const bool from_latched = c->prev_state == EPAC_STATE_QUICK_STOP_ACTIVE ||
                                  c->prev_state == EPAC_STATE_FAULT;
        if (from_latched) {
            /* a ClearFault in this tick may be followed, in the same tick, by
             * an Enable and even a new fault: any state then; without one
             * only Fault -> QuickStop on an EmergencyStop */
            const bool stopped = c->prev_state == EPAC_STATE_FAULT &&
                                 d->state == EPAC_STATE_QUICK_STOP_ACTIVE && estop_seen;
            if (!clear_fault_seen && !stopped) {
                return "left QuickStop/Fault without ClearFault";
            }
        }
    }
    if (c->have_prev && c->prev_state == EPAC_STATE_FAULT && d->state == EPAC_STATE_FAULT &&
        d->fault != c->prev_fault && !clear_fault_seen) {
        return "the fault cause changed while latched (the first cause stays)";
    }
    /* a cause exactly in Fault, in a stop toward it, and in a QuickStop (or a
     * stop toward one) that followed a Fault */
    if ((d->state == EPAC_STATE_FAULT && d->fault == EPAC_FAULT_NONE) ||
        (d->state == EPAC_STATE_STOPPING && d->stop_target == EPAC_STATE_FAULT &&
         d->fault == EPAC_FAULT_NONE) ||
        (d->fault != EPAC_FAULT_NONE && d->state != EPAC_STATE_FAULT &&
         d->state != EPAC_STATE_QUICK_STOP_ACTIVE && d->state != EPAC_STATE_STOPPING)) {
        return "a fault cause outside Fault/QuickStop/Stopping, or Fault without a cause";
    }
    /* the overspeed counter against the faults it counts */
    const uint32_t os = d->app.counters.overspeed;
    if (c->have_prev && os < c->prev_overspeed) {
        return "the overspeed counter went down (a rebuild or a command reset it)";
    }
    if (c->have_prev && os != c->prev_overspeed && d->state != EPAC_STATE_FAULT) {
        return "the overspeed counter moved without an overspeed fault";
    }
    if (c->have_prev && c->prev_state != EPAC_STATE_FAULT && d->state == EPAC_STATE_FAULT &&
        d->fault == EPAC_FAULT_OVERSPEED && os == c->prev_overspeed) {
        return "an Overspeed fault that the overspeed counter did not count";
    }
    c->prev_overspeed = os;
    c->have_prev = true;
    c->prev_state = d->state;
    c->prev_fault = d->fault;
    c->prev_target = d->stop_target;
    return NULL;
}

epac_can_frame_t drive_check_set_force_frame(unsigned node, float f_n, float f_rate_n_per_s)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = EPAC_CAN_ID(node, EPAC_CMD_SET_FORCE);
    f.dlc = EPAC_CAN_SET_FORCE_LENGTH;
    const struct epac_can_set_force_t m = {.force = f_n, .force_rate = f_rate_n_per_s};
    (void)epac_can_set_force_pack(f.data, &m, sizeof(f.data));
    return f;
}
