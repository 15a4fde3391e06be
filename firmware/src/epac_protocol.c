/*
 * epac_protocol.c - frames in, drive calls out; the drive's events and
 * read-only API in, frames out (see epac_protocol.h).  The codec (epac_can.h) and the signal ranges
 * (epac_can_limits.h) are generated from firmware/protocol/epac.dbc.
 */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "epac/epac_config.h"
#include "epac/epac_drive.h"
#include "epac/epac_protocol.h"
#include "epac/epac_txq.h"
#include "epac/epac_version.h"
#include "epac_can.h"
#include "epac_can_limits.h"

/* Why a frame was refused (or RX_OK). */
typedef enum { RX_OK, RX_DLC, RX_UNKNOWN, RX_NOT_FINITE, RX_RANGE, RX_STATE } rx_result_t;

void epac_protocol_init(epac_protocol_t *p)
{
    EPAC_ASSERT(p != NULL);
    memset(p, 0, sizeof(*p));
}

/* A frame of this node (node_id, the drive's: epac_drive_node_id). */
static epac_can_frame_t frame_for(uint8_t node_id, unsigned cmd, uint8_t dlc)
{
    const epac_can_frame_t f = {.id = EPAC_CAN_ID(node_id, cmd), .dlc = dlc};
    return f;   /* flags and data 0 */
}

static void push(epac_protocol_t *p, epac_txq_t *q, epac_txq_prio_t prio,
                 const epac_can_frame_t *f)
{
    if (!epac_txq_push(q, prio, f)) {
        p->hb_flags |= EPAC_HBF_TX_OVERFLOW;
    }
}

/* A drive status -> a refusal reason of the frame that asked for it. */
static rx_result_t rx_result(epac_status_t st)
{
    switch (st) {
    case EPAC_OK:               return RX_OK;
    case EPAC_ERR_NOT_FINITE:   return RX_NOT_FINITE;
    case EPAC_ERR_STATE:        return RX_STATE;
    case EPAC_ERR_READ_ONLY:    return RX_STATE;
    case EPAC_ERR_UNKNOWN_PARAM: return RX_UNKNOWN;
    default:                    return RX_RANGE;
    }
}

epac_param_status_t epac_protocol_param_status(epac_status_t st, const epac_param_fault_t *fault)
{
    const epac_constraint_t c = (fault != NULL) ? fault->constraint : EPAC_CONSTRAINT_NONE;
    if (st != EPAC_OK && c == EPAC_CONSTRAINT_PORT) {
        return EPAC_PSTATUS_PORT_REFUSED;
    }
    if (st != EPAC_OK && c == EPAC_CONSTRAINT_BRAKE) {
        return EPAC_PSTATUS_INCONSISTENT;
    }
    switch (st) {
    case EPAC_OK:                return EPAC_PSTATUS_OK;
    case EPAC_ERR_UNKNOWN_PARAM: return EPAC_PSTATUS_UNKNOWN_ID;
    case EPAC_ERR_STATE:         return EPAC_PSTATUS_REFUSED_IN_STATE;
    case EPAC_ERR_READ_ONLY:     return EPAC_PSTATUS_READ_ONLY;
    case EPAC_ERR_UNSTABLE:      return EPAC_PSTATUS_UNSTABLE;
    case EPAC_ERR_ORDER:         return EPAC_PSTATUS_INCONSISTENT;
    case EPAC_ERR_PORT:          return EPAC_PSTATUS_PORT_REFUSED;
    case EPAC_ERR_NO_STAGE:      return EPAC_PSTATUS_NO_STAGE;
    case EPAC_ERR_STAGE_OPEN:    return EPAC_PSTATUS_STAGE_OPEN;
    case EPAC_ERR_COUNT:         return EPAC_PSTATUS_COUNT_MISMATCH;
    default:                     return EPAC_PSTATUS_OUT_OF_RANGE;
    }
}

/* The ParamRefusal after a refused ParamWrite or ParamStage of id: the
 * constraint and its bound (fault). */
static void send_param_refusal(epac_protocol_t *p, epac_txq_t *q, const epac_drive_t *d,
                               uint8_t id, epac_status_t st, uint8_t op,
                               const epac_param_fault_t *fault)
{
    struct epac_can_param_refusal_t msg;
    (void)epac_can_param_refusal_init(&msg);
    msg.param_id = (fault->param != EPAC_PARAM_NONE) ? (uint8_t)fault->param : id;
    msg.op = op;
    msg.status = (uint8_t)epac_protocol_param_status(st, fault);
    msg.constraint = (uint8_t)fault->constraint;
    msg.bound = fault->bound;
    epac_can_frame_t f = frame_for(epac_drive_node_id(d), EPAC_CMD_PARAM_REFUSAL,
                                   EPAC_CAN_PARAM_REFUSAL_LENGTH);
    (void)epac_can_param_refusal_pack(f.data, &msg, sizeof(f.data));
    push(p, q, EPAC_TXQ_HIGH, &f);
}

/* ParamResponse with the value now in force (0 for an unknown id), or for
 * a value staged, that value; a refused write or stage is followed by its
 * ParamRefusal (fault). */
static void send_param_response(epac_protocol_t *p, epac_txq_t *q, const epac_drive_t *d,
                                uint8_t id, epac_status_t st, uint8_t op,
                                const epac_param_fault_t *fault, float staged)
{
    struct epac_can_param_response_t msg;
    (void)epac_can_param_response_init(&msg);
    float value = 0.0f;
    (void)epac_drive_param_read(d, (epac_param_id_t)id, &value);
    msg.param_id = id;
    msg.status = (uint8_t)epac_protocol_param_status(st, fault);
    msg.op = op;
    msg.value = (op == EPAC_POP_STAGE && st == EPAC_OK) ? staged : value;
    epac_can_frame_t f = frame_for(epac_drive_node_id(d), EPAC_CMD_PARAM_RESPONSE,
                                   EPAC_CAN_PARAM_RESPONSE_LENGTH);
    (void)epac_can_param_response_pack(f.data, &msg, sizeof(f.data));
    push(p, q, EPAC_TXQ_HIGH, &f);
    if (st != EPAC_OK) {
        p->hb_flags |= EPAC_HBF_PARAM_REFUSED;
        if (op != EPAC_POP_READ && fault != NULL) {
            send_param_refusal(p, q, d, id, st, op, fault);
        }
    }
}

static void send_version(epac_protocol_t *p, epac_txq_t *q, const epac_drive_t *d)
{
    struct epac_can_version_t msg;
    (void)epac_can_version_init(&msg);
    msg.fw_major = EPAC_FW_VERSION_MAJOR;
    msg.fw_minor = EPAC_FW_VERSION_MINOR;
    msg.fw_patch = EPAC_FW_VERSION_PATCH;
    msg.protocol_version = EPAC_PROTOCOL_VERSION;
    msg.node_id = epac_drive_node_id(d);
    msg.numeric = EPAC_CAN_VERSION_NUMERIC_FLOAT32_CHOICE;
    msg.device_type = EPAC_DEVICE_TYPE;
    epac_can_frame_t f =
        frame_for(epac_drive_node_id(d), EPAC_CMD_VERSION, EPAC_CAN_VERSION_LENGTH);
    (void)epac_can_version_pack(f.data, &msg, sizeof(f.data));
    push(p, q, EPAC_TXQ_HIGH, &f);
}

static rx_result_t rx_command(epac_drive_t *d, const epac_can_frame_t *f)
{
    if (f->dlc != EPAC_CAN_COMMAND_LENGTH) {
        return RX_DLC;
    }
    struct epac_can_command_t msg;
    (void)epac_can_command_unpack(&msg, f->data, f->dlc);
    if (!epac_can_command_command_is_in_range(msg.command)) {
        return RX_UNKNOWN;   /* no such command */
    }
    const epac_status_t st = epac_drive_command(d, (epac_drive_cmd_t)msg.command);
    if (st == EPAC_ERR_ACTUATOR) {
        return RX_OK;   /* carried out: the power stage refused, the drive faulted */
    }
    return (st == EPAC_ERR_RANGE) ? RX_UNKNOWN : rx_result(st);
}

static rx_result_t rx_set_velocity(epac_drive_t *d, const epac_can_frame_t *f)
{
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
    return rx_result(epac_drive_set_velocity(d, msg.vd, msg.vd_dot));
}

static rx_result_t rx_set_force(epac_drive_t *d, const epac_can_frame_t *f)
{
    if (f->dlc != EPAC_CAN_SET_FORCE_LENGTH) {
        return RX_DLC;
    }
    struct epac_can_set_force_t msg;
    (void)epac_can_set_force_unpack(&msg, f->data, f->dlc);
    if (!isfinite(msg.force) || !isfinite(msg.force_rate)) {
        return RX_NOT_FINITE;
    }
    if (!epac_can_set_force_force_is_in_range(msg.force) ||
        !epac_can_set_force_force_rate_is_in_range(msg.force_rate)) {
        return RX_RANGE;
    }
    return rx_result(epac_drive_set_force(d, msg.force, msg.force_rate));
}

static rx_result_t rx_param_read(epac_protocol_t *p, epac_txq_t *q, const epac_drive_t *d,
                                 const epac_can_frame_t *f)
{
    if (f->dlc != EPAC_CAN_PARAM_READ_LENGTH) {
        return RX_DLC;
    }
    struct epac_can_param_read_t msg;
    (void)epac_can_param_read_unpack(&msg, f->data, f->dlc);
    float value = 0.0f;
    const epac_status_t st = epac_drive_param_read(d, (epac_param_id_t)msg.param_id, &value);
    send_param_response(p, q, d, msg.param_id, st, EPAC_POP_READ, NULL, 0.0f);
    return rx_result(st);
}

/* A refusal of a write, stage or commit -> the reason the frame counts
 * under: the state (a stage that is not there or in the way), the id, or
 * the value (not finite, out of range, unstable, the port's). */
static rx_result_t rx_param_result(epac_status_t st, float value)
{
    switch (st) {
    case EPAC_OK:
        return RX_OK;
    case EPAC_ERR_STATE:
    case EPAC_ERR_READ_ONLY:
    case EPAC_ERR_NO_STAGE:
    case EPAC_ERR_STAGE_OPEN:
        return RX_STATE;
    case EPAC_ERR_UNKNOWN_PARAM:
        return RX_UNKNOWN;
    default:
        return isfinite(value) ? RX_RANGE : RX_NOT_FINITE;
    }
}

static rx_result_t rx_param_write(epac_protocol_t *p, epac_txq_t *q, epac_drive_t *d,
                                  const epac_can_frame_t *f)
{
    if (f->dlc != EPAC_CAN_PARAM_WRITE_LENGTH) {
        return RX_DLC;
    }
    struct epac_can_param_write_t msg;
    (void)epac_can_param_write_unpack(&msg, f->data, f->dlc);
    epac_param_fault_t *fault = &p->fault_last;
    const epac_status_t st =
        epac_drive_param_write_fault(d, (epac_param_id_t)msg.param_id, msg.value, fault);
    send_param_response(p, q, d, msg.param_id, st, EPAC_POP_WRITE, fault, 0.0f);
    return rx_param_result(st, msg.value);
}

static rx_result_t rx_param_stage(epac_protocol_t *p, epac_txq_t *q, epac_drive_t *d,
                                  const epac_can_frame_t *f)
{
    if (f->dlc != EPAC_CAN_PARAM_STAGE_LENGTH) {
        return RX_DLC;
    }
    struct epac_can_param_stage_t msg;
    (void)epac_can_param_stage_unpack(&msg, f->data, f->dlc);
    epac_param_fault_t *fault = &p->fault_last;
    const epac_status_t st =
        epac_drive_stage_put(d, (epac_param_id_t)msg.param_id, msg.value, fault);
    send_param_response(p, q, d, msg.param_id, st, EPAC_POP_STAGE, fault, msg.value);
    return rx_param_result(st, msg.value);
}

/* ParamCommit: Begin, Commit, Abort or Defaults, answered by one
 * ParamCommitResponse (with the refusal's parameter, constraint and bound). */
static rx_result_t rx_param_commit(epac_protocol_t *p, epac_txq_t *q, epac_drive_t *d,
                                   const epac_can_frame_t *f)
{
    if (f->dlc != EPAC_CAN_PARAM_COMMIT_LENGTH) {
        return RX_DLC;
    }
    struct epac_can_param_commit_t msg;
    (void)epac_can_param_commit_unpack(&msg, f->data, f->dlc);
    if (!epac_can_param_commit_op_is_in_range(msg.op)) {
        return RX_UNKNOWN;   /* no such operation */
    }
    epac_param_fault_t *fault = &p->fault_last;
    *fault = (epac_param_fault_t){EPAC_PARAM_NONE, EPAC_CONSTRAINT_NONE, 0.0f};
    uint32_t count = 0u;
    epac_status_t st = EPAC_OK;
    switch (msg.op) {
    case EPAC_COMMIT_OP_BEGIN:
        st = epac_drive_stage_begin(d);
        if (st == EPAC_ERR_STAGE_OPEN) {
            count = epac_drive_stage(d)->count;
            *fault = (epac_param_fault_t){EPAC_PARAM_NONE, EPAC_CONSTRAINT_STAGE_OPEN,
                                          (float)count};
        }
        break;
    case EPAC_COMMIT_OP_COMMIT:
        st = epac_drive_stage_commit(d, msg.count, fault, &count);
        break;
    case EPAC_COMMIT_OP_ABORT:
        st = epac_drive_stage_abort(d, &count);
        if (st == EPAC_ERR_NO_STAGE) {
            fault->constraint = (epac_constraint_t)epac_drive_stage(d)->last_end;
        }
        break;
    default:
        st = epac_drive_param_defaults(d, fault);
        break;
    }
    struct epac_can_param_commit_response_t r;
    (void)epac_can_param_commit_response_init(&r);
    r.op = msg.op;
    r.status = (uint8_t)epac_protocol_param_status(st, fault);
    r.count = (uint8_t)((count > 255u) ? 255u : count);
    r.bad_param_id = (uint8_t)fault->param;
    r.constraint = (uint8_t)fault->constraint;
    r.bound = fault->bound;
    epac_can_frame_t out = frame_for(epac_drive_node_id(d), EPAC_CMD_PARAM_COMMIT_RESPONSE,
                                     EPAC_CAN_PARAM_COMMIT_RESPONSE_LENGTH);
    (void)epac_can_param_commit_response_pack(out.data, &r, sizeof(out.data));
    push(p, q, EPAC_TXQ_HIGH, &out);
    if (st != EPAC_OK) {
        p->hb_flags |= EPAC_HBF_PARAM_REFUSED;
    }
    return rx_param_result(st, 0.0f);
}

void epac_protocol_queue_store_response(epac_protocol_t *p, epac_txq_t *q, const epac_drive_t *d,
                                        epac_store_op_t op, const epac_store_report_t *rep)
{
    EPAC_ASSERT(p != NULL && q != NULL && d != NULL && rep != NULL);
    struct epac_can_param_store_response_t msg;
    (void)epac_can_param_store_response_init(&msg);
    msg.op = (uint8_t)op;
    msg.status = (uint8_t)rep->result;
    msg.count = rep->count;
    msg.bad_param_id = (uint8_t)rep->bad_param;
    msg.seq = rep->seq;
    epac_can_frame_t f = frame_for(epac_drive_node_id(d), EPAC_CMD_PARAM_STORE_RESPONSE,
                                   EPAC_CAN_PARAM_STORE_RESPONSE_LENGTH);
    (void)epac_can_param_store_response_pack(f.data, &msg, sizeof(f.data));
    push(p, q, EPAC_TXQ_HIGH, &f);
    if (rep->result != EPAC_STORE_OK) {
        p->hb_flags |= EPAC_HBF_PARAM_REFUSED;
    }
}

/* ParamSave / ParamLoad: the drive does it (or refuses), the answer says
 * how it went.  Only a refusal in this state counts as a refused frame; a
 * store that is missing, empty or damaged is an answer, not a bad frame. */
static rx_result_t rx_param_store(epac_protocol_t *p, epac_txq_t *q, epac_drive_t *d,
                                  const epac_can_frame_t *f, bool save)
{
    if (f->dlc != 0u) {
        return RX_DLC;
    }
    epac_store_report_t *rep = &p->store_last;   /* in the instance: off the tick's stack */
    const epac_status_t st = save ? epac_drive_param_save(d, rep) : epac_drive_param_load(d, rep);
    epac_protocol_queue_store_response(p, q, d, save ? EPAC_STORE_OP_SAVE : EPAC_STORE_OP_LOAD,
                                       rep);
    return (st == EPAC_ERR_STATE && rep->result == EPAC_STORE_REFUSED_IN_STATE) ? RX_STATE : RX_OK;
}

static rx_result_t rx_port_status_query(epac_protocol_t *p, epac_txq_t *q, const epac_drive_t *d,
                                        const epac_can_frame_t *f)
{
    if (f->dlc != EPAC_CAN_PORT_STATUS_QUERY_LENGTH) {
        return RX_DLC;
    }
    epac_port_status_t ps;
    epac_hal_port_status(&ps);
    epac_protocol_queue_port_status(p, q, d, &ps);
    return RX_OK;
}

static rx_result_t rx_frame(epac_protocol_t *p, epac_txq_t *q, epac_drive_t *d,
                            const epac_can_frame_t *f, unsigned cmd, bool broadcast)
{
    if (f->dlc > 8u) {
        return RX_DLC;
    }
    if ((f->flags & EPAC_CAN_FLAG_RTR) != 0u) {
        return RX_UNKNOWN;
    }
    if (broadcast && cmd != EPAC_CMD_COMMAND) {
        return RX_UNKNOWN;   /* only the Command may be broadcast */
    }
    switch (cmd) {
    case EPAC_CMD_COMMAND:      return rx_command(d, f);
    case EPAC_CMD_SET_VELOCITY: return rx_set_velocity(d, f);
    case EPAC_CMD_SET_FORCE:    return rx_set_force(d, f);
    case EPAC_CMD_PARAM_READ:   return rx_param_read(p, q, d, f);
    case EPAC_CMD_PARAM_WRITE:  return rx_param_write(p, q, d, f);
    case EPAC_CMD_PARAM_STAGE:  return rx_param_stage(p, q, d, f);
    case EPAC_CMD_PARAM_COMMIT: return rx_param_commit(p, q, d, f);
    case EPAC_CMD_VERSION_QUERY:
        if (f->dlc != EPAC_CAN_VERSION_QUERY_LENGTH) {
            return RX_DLC;
        }
        send_version(p, q, d);
        return RX_OK;
    case EPAC_CMD_PARAM_SAVE:   return rx_param_store(p, q, d, f, true);
    case EPAC_CMD_PARAM_LOAD:   return rx_param_store(p, q, d, f, false);
    case EPAC_CMD_PORT_STATUS_QUERY: return rx_port_status_query(p, q, d, f);
    default:
        /* our own transmit ids (an id clash on the bus) and unused cmd ids */
        return RX_UNKNOWN;
    }
}

void epac_protocol_receive(epac_protocol_t *p, epac_txq_t *q, epac_drive_t *d,
                           const epac_can_frame_t *f)
{
    EPAC_ASSERT(p != NULL && q != NULL && d != NULL && f != NULL);
    epac_proto_counters_t *c = &p->counters;
    c->rx_frames++;
    if ((f->flags & EPAC_CAN_FLAG_ERR) != 0u) {
        c->rx_error_frames++;
        return;
    }
    const unsigned node = (unsigned)(f->id >> 5);
    const unsigned cmd = (unsigned)(f->id & 0x1Fu);
    const bool ours = node == epac_drive_node_id(d);
    const bool broadcast = node == EPAC_NODE_BROADCAST;
    if ((f->flags & EPAC_CAN_FLAG_EXT) != 0u || f->id > 0x7FFu || (!ours && !broadcast)) {
        c->rx_ignored++;   /* another node's traffic, or not our id space */
        return;
    }
    const rx_result_t r = rx_frame(p, q, d, f, cmd, broadcast);
    if (r == RX_OK) {
        c->rx_accepted++;
        return;
    }
    c->rx_rejected++;
    p->hb_flags |= EPAC_HBF_RX_REJECTED;
    switch (r) {
    case RX_DLC:        c->rej_dlc++; break;
    case RX_UNKNOWN:    c->rej_unknown++; break;
    case RX_NOT_FINITE: c->rej_not_finite++; break;
    case RX_RANGE:      c->rej_range++; break;
    case RX_STATE:      c->rej_state++; break;
    case RX_OK:         break;
    }
}

/* ---- periodic frames ----------------------------------------------------------- */

static float clampf(float v, float lo, float hi)
{
    return (v < lo) ? lo : ((v > hi) ? hi : v);
}

void epac_protocol_queue_telemetry(epac_protocol_t *p, epac_txq_t *q, const epac_drive_t *d)
{
    EPAC_ASSERT(p != NULL && q != NULL && d != NULL);
    epac_drive_sample_t st;
    epac_drive_sample(d, &st);
    const uint8_t seq = p->telemetry_seq++;
    const uint8_t node_id = epac_drive_node_id(d);
    /* the messages are initialised whole (no _init calls: every signal is
     * set here), the scaled signals clamped to their DBC range */
    const struct epac_can_telemetry_a_t a = {
        .seq = seq,
        .v = st.v_m_per_s,
        .vd = epac_can_telemetry_a_vd_encode(
            clampf(st.vd_m_per_s, EPAC_CAN_TELEMETRY_A_VD_MIN, EPAC_CAN_TELEMETRY_A_VD_MAX)),
    };
    epac_can_frame_t f = frame_for(node_id, EPAC_CMD_TELEMETRY_A, EPAC_CAN_TELEMETRY_A_LENGTH);
    (void)epac_can_telemetry_a_pack(f.data, &a, sizeof(f.data));
    push(p, q, EPAC_TXQ_LOW, &f);

    const struct epac_can_telemetry_b_t b = {
        .seq = seq,
        .u = st.u_n,
        .alpha_hat = epac_can_telemetry_b_alpha_hat_encode(
            clampf(st.alpha_hat, EPAC_CAN_TELEMETRY_B_ALPHA_HAT_MIN,
                   EPAC_CAN_TELEMETRY_B_ALPHA_HAT_MAX)),
    };
    f = frame_for(node_id, EPAC_CMD_TELEMETRY_B, EPAC_CAN_TELEMETRY_B_LENGTH);
    (void)epac_can_telemetry_b_pack(f.data, &b, sizeof(f.data));
    push(p, q, EPAC_TXQ_LOW, &f);

    const struct epac_can_telemetry_c_t c = {
        .seq = seq,
        .z_hat = st.zhat_m,
        .eo = epac_can_telemetry_c_eo_encode(
            clampf(st.e_o_m_per_s, EPAC_CAN_TELEMETRY_C_EO_MIN, EPAC_CAN_TELEMETRY_C_EO_MAX)),
    };
    f = frame_for(node_id, EPAC_CMD_TELEMETRY_C, EPAC_CAN_TELEMETRY_C_LENGTH);
    (void)epac_can_telemetry_c_pack(f.data, &c, sizeof(f.data));
    push(p, q, EPAC_TXQ_LOW, &f);

    const struct epac_can_telemetry_d_t ax = {
        .seq = seq,
        .state = (uint8_t)st.state,
        .fault_code = (uint8_t)st.fault,
        .flag_saturated = st.saturated ? 1u : 0u,
        .flag_model_bad = st.model_bad ? 1u : 0u,
        .flag_travel_brake = st.travel_brake ? 1u : 0u,
        .flag_setpoint_limited = st.setpoint_limited ? 1u : 0u,
        .flag_position_valid = st.pos_valid ? 1u : 0u,
        .position = clampf(st.pos_m, EPAC_CAN_TELEMETRY_D_POSITION_MIN,
                           EPAC_CAN_TELEMETRY_D_POSITION_MAX),
    };
    f = frame_for(node_id, EPAC_CMD_TELEMETRY_D, EPAC_CAN_TELEMETRY_D_LENGTH);
    (void)epac_can_telemetry_d_pack(f.data, &ax, sizeof(f.data));
    push(p, q, EPAC_TXQ_LOW, &f);
}

static uint16_t saturate_u16(uint32_t v)
{
    return (uint16_t)((v > 0xFFFFu) ? 0xFFFFu : v);
}

void epac_protocol_queue_heartbeat(epac_protocol_t *p, epac_txq_t *q, const epac_drive_t *d)
{
    EPAC_ASSERT(p != NULL && q != NULL && d != NULL);
    const uint16_t fl = p->hb_flags;
    struct epac_can_heartbeat_t hb;
    (void)epac_can_heartbeat_init(&hb);
    hb.state = (uint8_t)epac_drive_state(d);
    hb.fault_code = (uint8_t)epac_drive_fault(d);
    hb.flag_rx_rejected = (fl & EPAC_HBF_RX_REJECTED) ? 1u : 0u;
    hb.flag_tx_overflow = (fl & EPAC_HBF_TX_OVERFLOW) ? 1u : 0u;
    hb.flag_saturated = (fl & EPAC_HBF_SATURATED) ? 1u : 0u;
    hb.flag_adapt_frozen = (fl & EPAC_HBF_ADAPT_FROZEN) ? 1u : 0u;
    hb.flag_watchdog_on = epac_drive_watchdog_on(d) ? 1u : 0u;
    hb.flag_param_refused = (fl & EPAC_HBF_PARAM_REFUSED) ? 1u : 0u;
    hb.flag_port_alarm = (fl & EPAC_HBF_PORT_ALARM) ? 1u : 0u;
    hb.flag_param_store_bad = epac_drive_store_bad(d) ? 1u : 0u;
    hb.counter = p->hb_counter++;
    /* the counters as they are now, after this tick's other frames */
    hb.rx_error_count = saturate_u16(p->counters.rx_rejected);
    hb.tx_overflow_count = saturate_u16(q->overflow);
    epac_can_frame_t f =
        frame_for(epac_drive_node_id(d), EPAC_CMD_HEARTBEAT, EPAC_CAN_HEARTBEAT_LENGTH);
    (void)epac_can_heartbeat_pack(f.data, &hb, sizeof(f.data));
    push(p, q, EPAC_TXQ_STATUS, &f);
    p->hb_flags = 0u;
}

static uint8_t saturate_u8(uint32_t v)
{
    return (uint8_t)((v > 0xFFu) ? 0xFFu : v);
}

void epac_protocol_queue_port_status(epac_protocol_t *p, epac_txq_t *q, const epac_drive_t *d,
                                     const epac_port_status_t *ps)
{
    EPAC_ASSERT(p != NULL && q != NULL && d != NULL && ps != NULL);
    struct epac_can_port_status_t msg;
    (void)epac_can_port_status_init(&msg);
    msg.can_tec = ps->can_tec;
    msg.can_rec = ps->can_rec;
    msg.bus_off_count = saturate_u8(ps->can_bus_off_count);
    msg.clock_source = (uint8_t)ps->clock;
    msg.flag_error_passive = ps->can_error_passive ? 1u : 0u;
    msg.flag_bus_off = ps->can_bus_off ? 1u : 0u;
    msg.rx_overflow_count = saturate_u16(ps->can_rx_overflow);
    msg.tick_overrun_count = saturate_u16(ps->tick_overruns);
    epac_can_frame_t f =
        frame_for(epac_drive_node_id(d), EPAC_CMD_PORT_STATUS, EPAC_CAN_PORT_STATUS_LENGTH);
    (void)epac_can_port_status_pack(f.data, &msg, sizeof(f.data));
    push(p, q, EPAC_TXQ_STATUS, &f);
}

/* The tick's events that are heartbeat flags, with the flag each raises. */
#define FLAG_EVENTS \
    (EPAC_DRIVE_EV_SATURATED | EPAC_DRIVE_EV_ADAPT_FROZEN | EPAC_DRIVE_EV_PORT_ALARM)

static uint16_t event_flags(epac_drive_events_t ev)
{
    uint16_t fl = 0u;
    if ((ev & EPAC_DRIVE_EV_SATURATED) != 0u) {
        fl |= EPAC_HBF_SATURATED;
    }
    if ((ev & EPAC_DRIVE_EV_ADAPT_FROZEN) != 0u) {
        fl |= EPAC_HBF_ADAPT_FROZEN;
    }
    if ((ev & EPAC_DRIVE_EV_PORT_ALARM) != 0u) {
        fl |= EPAC_HBF_PORT_ALARM;
    }
    return fl;
}

void epac_protocol_report(epac_protocol_t *p, epac_txq_t *q, const epac_drive_t *d,
                          epac_drive_events_t events)
{
    EPAC_ASSERT(p != NULL && q != NULL && d != NULL);
    if (events == 0u) {
        return;   /* most ticks: nothing to report */
    }
    if ((events & FLAG_EVENTS) != 0u) {
        p->hb_flags |= event_flags(events);
    }
    if ((events & EPAC_DRIVE_EV_TELEMETRY) != 0u) {
        epac_protocol_queue_telemetry(p, q, d);
    }
    if ((events & EPAC_DRIVE_EV_HEARTBEAT) != 0u) {
        epac_protocol_queue_heartbeat(p, q, d);
    }
    if ((events & EPAC_DRIVE_EV_PORT_STATUS) != 0u) {
        /* after its heartbeat, on the same level */
        epac_protocol_queue_port_status(p, q, d, epac_drive_port(d));
    }
}
