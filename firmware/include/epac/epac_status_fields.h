/*
 * epac_status_fields.h - every field of the status snapshot
 * (epac_drive_status_t, epac_drive.h) in one list.  Three things are
 * generated from it:
 *  - the snapshot itself, copied from the drive (epac_drive_status,
 *    firmware/src/epac_drive.c: the drive's fields) and from the node
 *    (epac_node_status, firmware/src/epac_node.c: the link's fields);
 *  - its wire form on the PIL link, in this order (hal/pil/epac_pil_link.c:
 *    little-endian, PAD8 a zero byte that keeps the words aligned);
 *  - the drive's figures in summary.json (sil/sil_summary.c), under the
 *    names and in the objects given here.
 * A new field is one line here (and its member in epac_drive_status_t);
 * tests/test_status_fields.c checks that the list covers the struct and
 * that the three follow it.
 *
 * X(KIND, member, ctype, max, source, json_object, json_name)
 *   KIND     U8, BOOL, U32, F32; E8: an enum in a byte, valid 0..max (a
 *            byte beyond max is refused on the link); ID8: an enum in a
 *            byte, unchecked; PAD8: a zero byte on the link only
 *   member   the field in epac_drive_status_t (PAD8: a placeholder name)
 *   ctype    its C type (E8 and ID8: the enum's)
 *   source   its value: in the drive's fields (EPAC_STATUS_DRIVE_FIELDS_*)
 *            an expression of the drive d (o is &d->app.comp.out); in the
 *            link's (EPAC_STATUS_LINK_FIELDS) one of the node's protocol
 *            state p and transmit queue q
 *   json_object  JSON_NONE, JSON_DRIVE ("drive") or JSON_COUNTERS
 *            ("counters"); json_name the key there
 */
#ifndef EPAC_STATUS_FIELDS_H
#define EPAC_STATUS_FIELDS_H

/* The whole list, in its order: the drive's fields, the link's, the drive's. */
#define EPAC_STATUS_FIELDS(X) \
    EPAC_STATUS_DRIVE_FIELDS_A(X) EPAC_STATUS_LINK_FIELDS(X) EPAC_STATUS_DRIVE_FIELDS_B(X)

#define EPAC_STATUS_DRIVE_FIELDS_A(X) \
    X(E8, state, epac_drive_state_t, EPAC_STATE_STOPPING, d->state, JSON_NONE, "") \
    X(E8, fault, epac_fault_t, EPAC_FAULT_TRAVEL_LIMIT, d->fault, JSON_NONE, "") \
    X(BOOL, saturated, bool, 0, o->saturated, JSON_NONE, "") \
    X(BOOL, store_bad, bool, 0, d->store_bad, JSON_NONE, "") \
    X(U32, tick_count, uint32_t, 0, d->tick_count, JSON_DRIVE, "ticks") \
    X(F32, v_m_per_s, float, 0, d->app.v_meas_m_per_s, JSON_NONE, "") \
    X(F32, vd_m_per_s, float, 0, d->app.vd_used_m_per_s, JSON_NONE, "") \
    X(F32, vd_dot_m_per_s2, float, 0, d->app.vd_dot_used_m_per_s2, JSON_NONE, "") \
    X(F32, u_n, float, 0, d->app.u_n, JSON_NONE, "") \
    X(F32, vhat_m_per_s, float, 0, o->vhat_m_per_s, JSON_NONE, "") \
    X(F32, zhat_m, float, 0, o->zhat_m, JSON_NONE, "") \
    X(F32, alpha_hat, float, 0, o->alpha_hat, JSON_NONE, "") \
    X(F32, e_o_m_per_s, float, 0, o->e_o_m_per_s, JSON_NONE, "") \
    X(U32, drive.watchdog_trips, uint32_t, 0, d->counters.watchdog_trips, JSON_DRIVE, "watchdog_trips") \
    X(U32, drive.param_writes, uint32_t, 0, d->counters.param_writes, JSON_DRIVE, "param_writes") \
    X(U32, drive.telemetry_samples, uint32_t, 0, d->counters.telemetry_samples, JSON_DRIVE, "telemetry_samples") \
    X(U32, drive.heartbeats, uint32_t, 0, d->counters.heartbeats, JSON_DRIVE, "heartbeats") \
    X(U32, drive.param_saves, uint32_t, 0, d->counters.param_saves, JSON_NONE, "") \
    X(U32, drive.param_loads, uint32_t, 0, d->counters.param_loads, JSON_NONE, "") \
    X(U32, drive.port_reports, uint32_t, 0, d->counters.port_reports, JSON_NONE, "")

#define EPAC_STATUS_LINK_FIELDS(X) \
    X(U32, rx.rx_frames, uint32_t, 0, p->counters.rx_frames, JSON_DRIVE, "rx_frames") \
    X(U32, rx.rx_accepted, uint32_t, 0, p->counters.rx_accepted, JSON_DRIVE, "rx_accepted") \
    X(U32, rx.rx_rejected, uint32_t, 0, p->counters.rx_rejected, JSON_DRIVE, "rx_rejected") \
    X(U32, rx.rx_ignored, uint32_t, 0, p->counters.rx_ignored, JSON_DRIVE, "rx_ignored") \
    X(U32, rx.rx_error_frames, uint32_t, 0, p->counters.rx_error_frames, JSON_DRIVE, "rx_error_frames") \
    X(U32, rx.rej_dlc, uint32_t, 0, p->counters.rej_dlc, JSON_DRIVE, "rej_dlc") \
    X(U32, rx.rej_unknown, uint32_t, 0, p->counters.rej_unknown, JSON_DRIVE, "rej_unknown") \
    X(U32, rx.rej_not_finite, uint32_t, 0, p->counters.rej_not_finite, JSON_DRIVE, "rej_not_finite") \
    X(U32, rx.rej_range, uint32_t, 0, p->counters.rej_range, JSON_DRIVE, "rej_range") \
    X(U32, rx.rej_state, uint32_t, 0, p->counters.rej_state, JSON_DRIVE, "rej_state") \
    X(U32, tx_pushed, uint32_t, 0, q->pushed, JSON_DRIVE, "tx_pushed") \
    X(U32, tx_sent, uint32_t, 0, q->sent, JSON_DRIVE, "tx_sent") \
    X(U32, tx_overflow, uint32_t, 0, q->overflow, JSON_DRIVE, "tx_overflow")

#define EPAC_STATUS_DRIVE_FIELDS_B(X) \
    X(U32, app.ticks, uint32_t, 0, d->app.counters.ticks, JSON_NONE, "") \
    X(U32, app.sensor_faults, uint32_t, 0, d->app.counters.sensor_faults, JSON_COUNTERS, "sensor_faults") \
    X(U32, app.actuator_faults, uint32_t, 0, d->app.counters.actuator_faults, JSON_COUNTERS, "actuator_faults") \
    X(U32, app.comp_faults, uint32_t, 0, d->app.counters.comp_faults, JSON_COUNTERS, "compensator_faults") \
    X(U32, app.overspeed, uint32_t, 0, d->app.counters.overspeed, JSON_COUNTERS, "overspeed") \
    X(U32, app.exec_us_max, uint32_t, 0, d->app.counters.exec_us_max, JSON_NONE, "") \
    X(U32, comp.steps, uint32_t, 0, d->app.comp.counters.steps, JSON_NONE, "") \
    X(U32, comp.input_rejects, uint32_t, 0, d->app.comp.counters.input_rejects, JSON_COUNTERS, "input_rejects") \
    X(U32, comp.saturations, uint32_t, 0, d->app.comp.counters.saturations, JSON_COUNTERS, "saturations") \
    X(U32, comp.diverged, uint32_t, 0, d->app.comp.counters.diverged, JSON_COUNTERS, "diverged") \
    X(U32, adapt_frozen, uint32_t, 0, epac_compensator_frozen_count(&d->app.comp), JSON_COUNTERS, "adapt_frozen") \
    X(U8, port.can_tec, uint8_t, 0, d->port.can_tec, JSON_NONE, "") \
    X(U8, port.can_rec, uint8_t, 0, d->port.can_rec, JSON_NONE, "") \
    X(BOOL, port.can_error_passive, bool, 0, d->port.can_error_passive, JSON_NONE, "") \
    X(BOOL, port.can_bus_off, bool, 0, d->port.can_bus_off, JSON_NONE, "") \
    X(U32, port.can_bus_off_count, uint32_t, 0, d->port.can_bus_off_count, JSON_NONE, "") \
    X(U32, port.can_rx_overflow, uint32_t, 0, d->port.can_rx_overflow, JSON_NONE, "") \
    X(U32, port.tick_overruns, uint32_t, 0, d->port.tick_overruns, JSON_NONE, "") \
    X(E8, port.clock, epac_clock_source_t, EPAC_CLOCK_INTERNAL, d->port.clock, JSON_NONE, "") \
    X(PAD8, pad0, uint8_t, 0, 0, JSON_NONE, "") \
    X(PAD8, pad1, uint8_t, 0, 0, JSON_NONE, "") \
    X(PAD8, pad2, uint8_t, 0, 0, JSON_NONE, "") \
    X(E8, store_boot.result, epac_store_result_t, EPAC_STORE_IO_ERROR, d->store_boot.result, JSON_NONE, "") \
    X(U8, store_boot.count, uint8_t, 0, d->store_boot.count, JSON_NONE, "") \
    X(ID8, store_boot.bad_param, epac_param_id_t, 0, d->store_boot.bad_param, JSON_NONE, "") \
    X(PAD8, pad3, uint8_t, 0, 0, JSON_NONE, "") \
    X(U32, store_boot.seq, uint32_t, 0, d->store_boot.seq, JSON_NONE, "") \
    X(F32, pos_m, float, 0, epac_app_position_m(&d->app), JSON_NONE, "") \
    X(BOOL, pos_valid, bool, 0, d->app.pos_valid, JSON_NONE, "") \
    X(E8, stop_target, epac_drive_state_t, EPAC_STATE_STOPPING, \
      (d->state == EPAC_STATE_STOPPING) ? d->stop_target : d->state, JSON_NONE, "") \
    X(U8, setpoint_limited, uint8_t, 0, d->app.sp.limited, JSON_NONE, "") \
    X(BOOL, model_bad, bool, 0, \
      is_enabled_state(d->state) && epac_compensator_model_bad(&d->app.comp), JSON_NONE, "") \
    X(U32, drive.travel_stops, uint32_t, 0, d->counters.travel_stops, JSON_NONE, "") \
    X(U32, app.travel_stops, uint32_t, 0, d->app.counters.travel_stops, JSON_NONE, "")

/* bytes of one field on the PIL link */
#define EPAC_STATUS_WIRE_U8 1u
#define EPAC_STATUS_WIRE_BOOL 1u
#define EPAC_STATUS_WIRE_E8 1u
#define EPAC_STATUS_WIRE_ID8 1u
#define EPAC_STATUS_WIRE_PAD8 1u
#define EPAC_STATUS_WIRE_U32 4u
#define EPAC_STATUS_WIRE_F32 4u
#define EPAC_STATUS_WIRE_BYTES_(kind, m, t, max, src, jo, jn) + EPAC_STATUS_WIRE_##kind
/** The snapshot's length on the PIL link [bytes]. */
#define EPAC_STATUS_WIRE_BYTES (0u EPAC_STATUS_FIELDS(EPAC_STATUS_WIRE_BYTES_))

#endif /* EPAC_STATUS_FIELDS_H */
