/*
 * sil_summary.c - summary.json (see sil_summary.h).
 */
#include <math.h>
#include <stdbool.h>
#include "sil_params.h"
#include "sil_summary.h"
#include "epac/epac_status_fields.h"

/* One name per epac_mode_t, in its order (sil_cli.c's sil_mode_names). */
static const char *const mode_names[] = {"adaptive", "viscous", "none", "robust", "pi", "force"};
_Static_assert(sizeof(mode_names) / sizeof(mode_names[0]) == EPAC_MODE_COUNT,
               "mode_names needs one name per epac_mode_t");

const char *sil_status_str(sil_status_t st)
{
    switch (st) {
    case SIL_OK:         return "ok";
    case SIL_ERR_IO:     return "io-error";
    case SIL_ERR_CONFIG: return "config-error";
    case SIL_ERR_FAULT:  return "fault";
    }
    return "?";
}

static void json_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (const char *c = s; *c != '\0'; c++) {
        if (*c == '"' || *c == '\\') {
            fputc('\\', f);
        }
        if ((unsigned char)*c < 0x20u) {
            fprintf(f, "\\u%04x", (unsigned)(unsigned char)*c);
        } else {
            fputc(*c, f);
        }
    }
    fputc('"', f);
}

/* "key": number (null for NaN/Inf), with a comma unless last */
static void json_num(FILE *f, const char *indent, const char *key, double v, bool last)
{
    if (isfinite(v)) {
        fprintf(f, "%s\"%s\": %.9g%s\n", indent, key, v, last ? "" : ",");
    } else {
        fprintf(f, "%s\"%s\": null%s\n", indent, key, last ? "" : ",");
    }
}

static void json_u64(FILE *f, const char *indent, const char *key, uint64_t v, bool last)
{
    fprintf(f, "%s\"%s\": %llu%s\n", indent, key, (unsigned long long)v, last ? "" : ",");
}

/* The status fields that epac_status_fields.h puts in the JSON object obj,
 * one per line, in the list's order, each but the first after a comma (the
 * caller ends the line of the last).  The object's name is the caller's. */
enum { JSON_NONE, JSON_DRIVE, JSON_COUNTERS };
#define JSON_FIELD_U32(m, jo, jn) \
    if ((jo) == obj) { \
        fprintf(f, "%s    \"%s\": %llu", sep, jn, (unsigned long long)d->m); \
        sep = ",\n"; \
    }
#define JSON_FIELD_OTHER(jo) _Static_assert((jo) == JSON_NONE, "summary.json takes U32 fields");
#define JSON_FIELD_U8(m, jo, jn) JSON_FIELD_OTHER(jo)
#define JSON_FIELD_BOOL(m, jo, jn) JSON_FIELD_OTHER(jo)
#define JSON_FIELD_E8(m, jo, jn) JSON_FIELD_OTHER(jo)
#define JSON_FIELD_ID8(m, jo, jn) JSON_FIELD_OTHER(jo)
#define JSON_FIELD_PAD8(m, jo, jn) JSON_FIELD_OTHER(jo)
#define JSON_FIELD_F32(m, jo, jn) JSON_FIELD_OTHER(jo)
#define JSON_STATUS_FIELD(kind, m, t, max, src, jo, jn) JSON_FIELD_##kind(m, jo, jn)
static void json_status_fields(FILE *f, const epac_drive_status_t *d, int obj)
{
    const char *sep = "";
    EPAC_STATUS_FIELDS(JSON_STATUS_FIELD)
    (void)sep;
}

/* Every firmware and drive parameter of s, then the SIL's of rc. */
static void write_params(FILE *f, const char *key, const epac_settings_t *s,
                         const sil_run_config_t *rc, bool last)
{
    fprintf(f, "  \"%s\": {\n", key);
    for (int i = 1; i < (int)EPAC_PARAM_DRIVE_END; i++) {
        const epac_param_info_t *info = epac_param_info((epac_param_id_t)i);
        float v = 0.0f;
        if (info != NULL && epac_settings_get(s, (epac_param_id_t)i, &v) == EPAC_OK) {
            json_num(f, "    ", info->name, (double)v, false);
        }
    }
    for (size_t i = 0; i < sil_params_count; i++) {
        json_num(f, "    ", sil_params[i].name, sil_param_get(rc, &sil_params[i]),
                 i + 1 == sil_params_count);
    }
    fprintf(f, "  }%s\n", last ? "" : ",");
}

int sil_summary_write(FILE *f, const sil_summary_t *s)
{
    const sil_run_config_t *rc = s->rc;
    const sil_run_result_t *r = s->res;
    const sil_metrics_result_t *m = &r->metrics;
    const epac_drive_status_t *d = &r->drive;
    const char *in1 = "    ";
    fprintf(f, "{\n  \"scenario\": ");
    json_string(f, s->scenario);
    fprintf(f, ",\n");
    fprintf(f, "  \"mode\": \"%s\",\n", mode_names[rc->fw.mode]);
    fprintf(f, "  \"duration_s\": %.9g,\n", rc->duration_s);
    fprintf(f, "  \"rate_hz\": %.9g,\n", rc->rate_hz);
    fprintf(f, "  \"substeps\": %u,\n", rc->world.substeps);
    fprintf(f, "  \"seed\": %llu,\n", (unsigned long long)s->seed);
    fprintf(f, "  \"ticks\": %llu,\n", (unsigned long long)r->ticks);

    fprintf(f, "  \"outcome\": {\n    \"status\": \"%s\",\n    \"reason\": ",
            sil_status_str(r->status));
    json_string(f, r->reason);
    fprintf(f, ",\n");
    json_num(f, in1, "first_fault_t_s", r->first_fault_t_s, false);
    json_u64(f, in1, "report_mismatch_ticks", r->report_mismatch, true);
    fprintf(f, "  },\n");

    fprintf(f, "  \"metrics\": {\n");
    json_num(f, in1, "t_start_s", rc->metrics.t_start_s, false);
    json_num(f, in1, "edge_window_s", rc->metrics.exclude_after_edge_s, false);
    json_num(f, in1, "rms_err_m_per_s", m->rms_err_m_per_s, false);
    json_num(f, in1, "max_err_m_per_s", m->max_abs_err_m_per_s, false);
    json_num(f, in1, "rms_z_err_m", m->rms_zerr_m, false);
    json_num(f, in1, "alpha_hat_min", m->alpha_min, false);
    json_num(f, in1, "alpha_hat_max", m->alpha_max, false);
    json_num(f, in1, "alpha_hat_final", m->alpha_final, false);
    json_num(f, in1, "max_abs_u_n", m->max_abs_u_n, false);
    json_u64(f, in1, "window_samples", m->n_window, true);
    fprintf(f, "  },\n");

    fprintf(f, "  \"counters\": {\n");
    json_status_fields(f, d, JSON_COUNTERS);
    fprintf(f, ",\n");
    json_u64(f, in1, "model_bad_ticks", r->model_bad_ticks, true);
    fprintf(f, "  },\n");

    fprintf(f, "  \"plant\": {\n");
    json_u64(f, in1, "end_stop_hits", r->end_stop_hits, false);
    json_num(f, in1, "first_end_stop_t_s", r->first_end_stop_t_s, true);
    fprintf(f, "  },\n");

    if (s->live != NULL) {
        fprintf(f, "  \"live\": {\n");
        fprintf(f, "    \"wall_s\": %.6f,\n", s->live->wall_s);
        json_u64(f, in1, "overruns", s->live->overruns, false);
        json_u64(f, in1, "stalls", s->live->stalls, false);
        json_u64(f, in1, "missed_ticks", s->live->missed_ticks, false);
        json_u64(f, in1, "stalls_left_out", s->live->stalls_left_out, false);
        json_num(f, in1, "stall_max_s", s->live->stall_max_s, false);
        fprintf(f, "    \"late_max_s\": %.6f,\n", s->live->late_max_s);
        json_u64(f, in1, "shifts", s->live->shifts, false);
        json_num(f, in1, "shifted_s", s->live->shifted_s, false);
        fprintf(f, "    \"port\": %u,\n", s->live->port);
        fprintf(f, "    \"ended_by\": \"%s\",\n", s->live->ended_by != NULL ? s->live->ended_by : "");
        fprintf(f, "    \"ended_by_pid\": %d,\n", s->live->ended_by_pid);
        /* what the outside masters sent, and every fault of the session */
        json_u64(f, in1, "master_frames", r->bus.rx_frames, false);
        json_u64(f, in1, "fault_events", s->live->fault_events, false);
        fprintf(f, "    \"faults\": [");
        const uint64_t kept = s->live->fault_events < SIL_LIVE_FAULT_EVENTS
                                  ? s->live->fault_events : SIL_LIVE_FAULT_EVENTS;
        for (uint64_t i = 0; i < kept; i++) {
            const sil_live_fault_t *e = &s->live->faults[i];
            fprintf(f, "%s{\"t_s\": %.6f, \"state\": \"%s\", \"fault\": \"%s\"}", i ? ", " : "",
                    e->t_s, epac_drive_state_str((epac_drive_state_t)e->state),
                    epac_drive_fault_str((epac_fault_t)e->fault));
        }
        fprintf(f, "]\n");
        fprintf(f, "  },\n");
    }
    fprintf(f, "  \"drive\": {\n");
    fprintf(f, "    \"final_state\": \"%s\",\n", epac_drive_state_str(d->state));
    fprintf(f, "    \"final_fault\": \"%s\",\n", epac_drive_fault_str(d->fault));
    json_status_fields(f, d, JSON_DRIVE);
    fprintf(f, "\n");
    fprintf(f, "  },\n");
    if (rc->bus_spec != NULL) {
        fprintf(f, "  \"bus\": {\n    \"spec\": ");
        json_string(f, rc->bus_spec);
        fprintf(f, ",\n    \"node\": %u,\n", (unsigned)rc->drive.node_id);
        /* the drive's figures again, under the names the tools have read */
        fprintf(f, "    \"final_state\": \"%s\",\n", epac_drive_state_str(d->state));
        fprintf(f, "    \"final_fault\": \"%s\",\n", epac_drive_fault_str(d->fault));
        json_u64(f, in1, "frames_on_bus", r->bus.tx_frames + r->bus.rx_frames, false);
        json_u64(f, in1, "socket_drops", r->bus.socket_drops, false);
        json_u64(f, in1, "queue_drops", r->bus.rx_queue_drops, false);
        json_u64(f, in1, "tx_errors", r->bus.tx_errors, false);
        json_u64(f, in1, "error_frames", r->bus.error_frames, false);
        json_u64(f, in1, "bad_client_lines", r->bus.bad_client_lines, false);
        json_u64(f, in1, "clients_connected", r->bus.clients_connected, false);
        json_u64(f, in1, "client_drops", r->bus.client_drops, false);
        json_u64(f, in1, "capacity_drops", r->bus.capacity_drops, false);
        json_u64(f, in1, "bus_bits", r->bus.bus_bits, false);
        json_u64(f, in1, "clients_unrecorded", r->bus.clients_unrecorded, false);
        json_u64(f, in1, "master_sent", r->master_sent, false);
        json_u64(f, in1, "master_received", r->master_received, false);
        json_u64(f, in1, "drive_rx_accepted", d->rx.rx_accepted, false);
        json_u64(f, in1, "drive_rx_rejected", d->rx.rx_rejected, false);
        json_u64(f, in1, "drive_rx_ignored", d->rx.rx_ignored, false);
        json_u64(f, in1, "drive_tx_frames", d->tx_sent, false);
        json_u64(f, in1, "drive_tx_overflow", d->tx_overflow, false);
        json_u64(f, in1, "telemetry_samples", d->drive.telemetry_samples, false);
        json_u64(f, in1, "watchdog_trips", d->drive.watchdog_trips, false);
        /* socketcand: one record per client */
        fprintf(f, "    \"clients\": [");
        for (size_t i = 0; i < r->n_clients; i++) {
            const sil_bus_client_stats_t *c = &r->clients[i];
            const char *in2 = "        ";
            fprintf(f, "%s\n      {\n        \"peer\": ", i ? "," : "");
            json_string(f, c->peer);
            fprintf(f, ",\n");
            json_num(f, in2, "connect_s", c->connect_s, false);
            json_num(f, in2, "disconnect_s", c->connected ? (double)NAN : c->disconnect_s, false);
            json_u64(f, in2, "bytes_in", c->bytes_in, false);
            json_u64(f, in2, "commands", c->commands, false);
            json_u64(f, in2, "bad_lines", c->bad_lines, false);
            json_u64(f, in2, "frames_in", c->frames_in, false);
            json_u64(f, in2, "drops_capacity", c->drops_capacity, false);
            json_u64(f, in2, "drops_out", c->drops_out, false);
            json_u64(f, in2, "queue_max", c->queue_max, true);
            fprintf(f, "      }");
        }
        fprintf(f, "%s]\n", r->n_clients ? "\n    " : "");
        fprintf(f, "  },\n");
    }
    if (r->pil) {
        fprintf(f, "  \"pil\": {\n    \"target\": \"qemu-system-arm -M netduinoplus2\",\n");
        fprintf(f, "    \"image\": ");
        json_string(f, (rc->pil != NULL && rc->pil->elf != NULL) ? rc->pil->elf
                                                                : "build/stm32f405/epac-pil.elf");
        fprintf(f, ",\n");
        json_u64(f, in1, "mcu_clock_source", r->pil_mcu_clock, false);
        json_u64(f, in1, "tick_resends", r->pil_resends, false);
        json_u64(f, in1, "frames_dropped", r->pil_bridge_drops, false);
        json_u64(f, in1, "exec_instr_max", r->pil_exec_instr_max, false);
        json_num(f, in1, "exec_instr_mean", r->pil_exec_instr_mean, true);
        fprintf(f, "  },\n");
    }
    if (rc->param_store_path != NULL) {
        const epac_store_report_t *b = &d->store_boot;
        const epac_param_info_t *bad = epac_param_info(b->bad_param);
        fprintf(f, "  \"param_store\": {\n    \"path\": ");
        json_string(f, rc->param_store_path);
        fprintf(f, ",\n    \"boot\": \"%s\",\n", epac_drive_store_result_str(b->result));
        fprintf(f, "    \"boot_bad_param\": ");
        if (bad != NULL) {
            json_string(f, bad->name);
        } else {
            fprintf(f, "null");
        }
        fprintf(f, ",\n");
        json_u64(f, in1, "boot_seq", b->seq, false);
        json_u64(f, in1, "boot_count", b->count, false);
        fprintf(f, "    \"store_bad_end\": %s,\n", d->store_bad ? "true" : "false");
        json_u64(f, in1, "saves", d->drive.param_saves, false);
        json_u64(f, in1, "loads", d->drive.param_loads, false);
        json_u64(f, in1, "file_writes", r->store_writes, true);
        fprintf(f, "  },\n");
    }
    write_params(f, "params", &r->settings_start, rc, false);
    write_params(f, "params_end", &r->settings_end, rc, true);
    fprintf(f, "}\n");
    return ferror(f) ? -1 : 0;
}
