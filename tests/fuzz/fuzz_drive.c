/*
 * fuzz_drive.c - libFuzzer target for the drive's receive path (issue: the
 * drive/SIL seam).  The input is a program: each byte picks an operation,
 * the bytes after it are its operands (missing operands read as 0):
 *
 *   0..5  a frame for the next tick: 2 bytes id selector and cmd id, 1 byte
 *         DLC (0..15), 1 byte flags (mostly 0), 8 payload bytes; the id
 *         selector makes most frames the drive's own or the broadcast, so
 *         the fuzzer spends its time inside the protocol
 *   6, 7  a tick (the clock moves 1 ms first)
 *   8     a time step without a tick: the clock jumps 1..256 ms
 *   9     the encoder: 4 bytes of float velocity, or a read failure
 *   10    the actuator refuses / accepts; the CAN controller takes 0..3
 *         frames per tick or is unlimited; the power stage refuses to
 *         switch on / switches
 *   13    the parameter store: present or not, writes failing or not, one
 *         bit of the stored record flipped; or a restart of the drive (its
 *         init loads the store)
 *   11    a valid SetVelocity with two floats from the input (exact bits);
 *         in the force mode a SetForce of two (the force and its rate)
 *   12    a ParamWrite of parameter (byte < 128) with a float value (4
 *         bytes); a byte >= 128 is an atomic set's frame instead (bits 6-5):
 *         0 a ParamStage of parameter (bits 5-0) with a float value, 1 a
 *         ParamCommit Commit of count (bits 4-0), 2 a Begin, 3 an Abort
 *         (bit 4 clear) or Defaults (set)
 *   14    the port's force limit: none, 100 N, or one the drive cannot use
 *         (1e-4 N, 2e7 N, 0)
 *
 * Force mode (bit 4 of the first byte): the drive runs in the force mode
 * (mode 5, SetForce), in either of the two modes below; otherwise the
 * paper's mode, or the PI mode on the axis.
 *
 * Axis mode (the first byte odd): the drive has its defaults (stops of
 * category 1, a_max) and travel limits [-0.1, 0.1] m, and moves an axis
 * (tests/support/axis_sim.h) whose encoder it reads; the input's frames are
 * every kind but parameter writes and atomic sets (which could move the limits themselves
 * or weaken the braking), and the operations on time and the HAL (8, 9,
 * 10, 13, 14: a stalled clock leaves the axis unwatched,
 * a sensor that fails cuts the force and lets the axis coast) are left
 * out.  Then, whatever the frames: the axis never reaches an end of its
 * travel, 5 mm beyond each limit.
 *
 * After every tick the drive's invariants hold (tests/support/
 * drive_check.h): finite force, 0 N unless OperationEnabled, state and
 * application agree, the power stage on exactly when enabled, the store
 * never written with it on, rx and tx counters add up, watchdog and
 * heartbeat on time, and sent in its tick whatever the receive load while
 * the CAN controller takes every frame, EmergencyStop latched until
 * ClearFault.  Frame by frame (the fake's receive hook runs before each
 * frame is handed over, and once more after the tick's last): a frame the
 * drive refused changed nothing, neither a setting (every parameter, bit
 * for bit), nor the state, the fault, the set-point, the watchdog's stamp,
 * the stored record or the counters of what the drive did.  A broken
 * invariant aborts (a finding).  Build: make build/fuzz/fuzz_drive (clang, libFuzzer,
 * ASan + UBSan); run: make fuzz.
 */
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "axis_sim.h"
#include "drive_check.h"
#include "epac/epac_node.h"
#include "epac_can.h"
#include "fake_hal.h"

#define NODE 7u
#define MAX_TICKS 300u    /* per input: keeps every execution short; time jumps (op 8) reach further */

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

typedef struct {
    const uint8_t *p;
    size_t n;
} input_t;

static uint8_t take(input_t *in)
{
    if (in->n == 0u) {
        return 0u;
    }
    in->n--;
    return *in->p++;
}

static float take_float(input_t *in)
{
    uint8_t b[4];
    for (int i = 0; i < 4; i++) {
        b[i] = take(in);
    }
    float f;
    memcpy(&f, b, sizeof(f));
    return f;
}

#define AXIS_LIMIT_M 0.1f
#define AXIS_END_M 0.105     /* the travel's ends, beyond the limits */

static epac_node_t dut;
static drive_check_t check;
static bool axis_mode;
static bool force_mode;
static axis_sim_t axis;
static bool tick_clear;
static bool tick_estop;

/* What a refused frame must leave as it was. */
typedef struct {
    epac_drive_state_t state;
    epac_fault_t fault;
    uint32_t param_bits[EPAC_PARAM_DRIVE_END];   /* every parameter's value, as bits */
    float vd, vd_dot;
    float fd;
    uint32_t last_setvel_us;
    uint32_t store_seq;
    bool store_bad;
    bool motor_enabled;
    size_t store_len;
    uint32_t store_writes;
    epac_drive_counters_t counters;
} frame_snap_t;

static frame_snap_t snap_before;
static bool frame_pending;           /* a frame went in since the last snapshot */
static uint32_t rejected_before;

static void take_snap(frame_snap_t *sn)
{
    memset(sn, 0, sizeof(*sn));
    sn->state = dut.drive.state;
    sn->fault = dut.drive.fault;
    for (int id = 1; id < (int)EPAC_PARAM_DRIVE_END; id++) {
        float v = 0.0f;
        if (epac_drive_param_read(&dut.drive, (epac_param_id_t)id, &v) == EPAC_OK) {
            memcpy(&sn->param_bits[id], &v, sizeof(v));
        }
    }
    sn->vd = dut.drive.app.sp.cmd_vd_m_per_s;
    sn->vd_dot = dut.drive.app.sp.cmd_ad_m_per_s2;
    sn->fd = dut.drive.app.fd_n;
    sn->last_setvel_us = dut.drive.last_setvel_us;
    sn->store_seq = dut.drive.store_seq;
    sn->store_bad = dut.drive.store_bad;
    sn->motor_enabled = fake_hal.motor_enabled;
    sn->store_len = fake_hal.store_len;
    sn->store_writes = fake_hal.store_writes;
    sn->counters = dut.drive.counters;
}

static bool snap_equal(const frame_snap_t *a, const frame_snap_t *b)
{
    return a->state == b->state && a->fault == b->fault &&
           memcmp(a->param_bits, b->param_bits, sizeof(a->param_bits)) == 0 &&
           memcmp(&a->vd, &b->vd, sizeof(a->vd)) == 0 &&
           memcmp(&a->vd_dot, &b->vd_dot, sizeof(a->vd_dot)) == 0 &&
           memcmp(&a->fd, &b->fd, sizeof(a->fd)) == 0 &&
           a->last_setvel_us == b->last_setvel_us && a->store_seq == b->store_seq &&
           a->store_bad == b->store_bad && a->motor_enabled == b->motor_enabled &&
           a->store_len == b->store_len && a->store_writes == b->store_writes &&
           memcmp(&a->counters, &b->counters, sizeof(a->counters)) == 0;
}

/* The frame handed over last is done: if the drive refused it, nothing it
 * could have changed did. */
static void settle_frame(void)
{
    if (!frame_pending) {
        return;
    }
    frame_pending = false;
    if (dut.proto.counters.rx_rejected == rejected_before) {
        return;
    }
    frame_snap_t now;
    take_snap(&now);
    if (!snap_equal(&snap_before, &now)) {
        fprintf(stderr, "fuzz_drive: invariant broken: a refused frame changed the drive "
                        "(state %d -> %d, fault %d -> %d)\n",
                (int)snap_before.state, (int)now.state, (int)snap_before.fault, (int)now.fault);
        abort();
    }
}

static unsigned frames_in_tick;      /* frames handed over in this tick */

/* The fake's receive hook: before each frame is handed over (and at the
 * call that finds none). */
static void on_can_receive(void)
{
    settle_frame();
    if (fake_hal.can_rx_count > 0u) {
        frames_in_tick++;
        take_snap(&snap_before);
        rejected_before = dut.proto.counters.rx_rejected;
        frame_pending = true;
    }
}

/* The fake's clock hook: a tick that took its most frames reads the clock
 * next, with its last frame done (earlier reads are those a frame makes
 * itself, an accepted Enable's or SetVelocity's stamp). */
static void on_time_read(void)
{
    if (frames_in_tick >= EPAC_RX_MAX_PER_TICK) {
        settle_frame();
    }
}

static void note(const epac_can_frame_t *f)
{
    const unsigned node = (unsigned)(f->id >> 5);
    if ((f->id & 0x1Fu) == EPAC_CMD_COMMAND && f->dlc == 1u && f->flags == 0u &&
        (node == NODE || node == EPAC_NODE_BROADCAST)) {
        tick_clear |= f->data[0] == EPAC_CAN_COMMAND_COMMAND_CLEAR_FAULT_CHOICE;
        tick_estop |= f->data[0] == EPAC_CAN_COMMAND_COMMAND_EMERGENCY_STOP_CHOICE;
    }
}

static void inject(const epac_can_frame_t *f)
{
    if (fake_hal.can_rx_count >= FAKE_HAL_CAN_RX_MAX) {
        return;   /* the controller's FIFO is full: the frame never arrives */
    }
    note(f);
    fake_hal_can_inject(f);
    check.injected++;
}

static void do_tick(void)
{
    fake_hal.clock_us += 1000u;
    frames_in_tick = 0u;
    if (axis_mode) {
        axis_sim_sense(&axis);
    }
    (void)epac_node_tick(&dut);
    if (axis_mode) {
        axis_sim_move(&axis);
        if (!(fabs(axis.x_m) < AXIS_END_M)) {
            fprintf(stderr, "fuzz_drive: invariant broken: the axis reached an end of its "
                            "travel (x = %g m, state %d, fault %d)\n",
                    axis.x_m, (int)dut.drive.state, (int)dut.drive.fault);
            abort();
        }
    }
    if (frame_pending) {
        fprintf(stderr, "fuzz_drive: a frame of the tick was never settled\n");
        abort();
    }
    const char *broken = drive_check_tick(&check, &dut, tick_clear, tick_estop);
    if (broken != NULL) {
        fprintf(stderr, "fuzz_drive: invariant broken: %s (state %d, fault %d)\n", broken,
                (int)dut.drive.state, (int)dut.drive.fault);
        abort();
    }
    /* frames left waiting (more than a tick takes) keep their marks */
    if (fake_hal.can_rx_count == 0u) {
        tick_clear = false;
        tick_estop = false;
    }
}

static epac_can_frame_t frame_from(input_t *in)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    const uint8_t sel = take(in);
    const uint8_t cmd = take(in);
    unsigned node = NODE;
    switch (sel & 7u) {
    case 5u: node = EPAC_NODE_BROADCAST; break;
    case 6u: node = (unsigned)(sel >> 3) & 63u; break;   /* any node */
    case 7u: node = (unsigned)(sel >> 2); break;         /* beyond 11 bits too */
    default: break;
    }
    f.id = (uint32_t)((node << 5) | (cmd & 0x1Fu));
    f.dlc = (uint8_t)(take(in) & 0x0Fu);
    const uint8_t fl = take(in);
    f.flags = ((fl & 0xF0u) == 0xF0u) ? (uint8_t)(fl & 0x07u) : 0u;
    for (int i = 0; i < 8; i++) {
        f.data[i] = take(in);
    }
    return f;
}

static void start_drive(void)
{
    drive_check_init(&check);
    /* frames still waiting in the fake (a restart between an inject and
     * the tick) keep their marks: the new drive takes them */
    if (fake_hal.can_rx_count == 0u) {
        tick_clear = false;
        tick_estop = false;
    }
    epac_config_f32_t cfg;
    epac_drive_config_t dcfg;
    epac_config_default_f32(&cfg);
    epac_drive_config_default(&dcfg);
    dcfg.node_id = NODE;
    if (force_mode) {
        cfg.mode = EPAC_MODE_FORCE;
    }
    if (axis_mode) {
        cfg.mode = force_mode ? EPAC_MODE_FORCE : EPAC_MODE_PI;
        dcfg.pos_min_m = -AXIS_LIMIT_M;
        dcfg.pos_max_m = AXIS_LIMIT_M;
    }
    const epac_status_t st = epac_node_init(&dut, &cfg, &dcfg, NULL);
    if (st == EPAC_ERR_PORT && !epac_app_port_limit_usable(fake_hal.force_limit_n)) {
        /* refused at init, as it must be: start with a port that can */
        fake_hal.force_limit_n = INFINITY;
        if (epac_node_init(&dut, &cfg, &dcfg, NULL) != EPAC_OK) {
            abort();
        }
    } else if (st != EPAC_OK) {
        abort();
    }
    /* frames still waiting in the fake are the new drive's to take; its
     * transmit count starts again with the drive's */
    check.injected = fake_hal.can_rx_count;
    fake_hal.can_tx_count = 0u;
}

static void setvel(float vd, float vd_dot)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = EPAC_CAN_ID(NODE, EPAC_CMD_SET_VELOCITY);
    f.dlc = EPAC_CAN_SET_VELOCITY_LENGTH;
    const struct epac_can_set_velocity_t m = {.vd = vd, .vd_dot = vd_dot};
    (void)epac_can_set_velocity_pack(f.data, &m, sizeof(f.data));
    inject(&f);
}

static void setforce(float f_n, float f_rate_n_per_s)
{
    const epac_can_frame_t f = drive_check_set_force_frame(NODE, f_n, f_rate_n_per_s);
    inject(&f);
}

/* An atomic set's frame (op 12 with a byte >= 128, see the header). */
static void param_set_frame(uint8_t how, input_t *in)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    const unsigned kind = (how >> 5) & 3u;
    if (kind == 0u) {
        f.id = EPAC_CAN_ID(NODE, EPAC_CMD_PARAM_STAGE);
        f.dlc = EPAC_CAN_PARAM_STAGE_LENGTH;
        const struct epac_can_param_stage_t m = {.param_id = (uint8_t)(how & 0x3Fu),
                                                 .value = take_float(in)};
        (void)epac_can_param_stage_pack(f.data, &m, sizeof(f.data));
    } else {
        static const uint8_t ops[] = {EPAC_COMMIT_OP_COMMIT, EPAC_COMMIT_OP_BEGIN,
                                      EPAC_COMMIT_OP_ABORT};
        f.id = EPAC_CAN_ID(NODE, EPAC_CMD_PARAM_COMMIT);
        f.dlc = EPAC_CAN_PARAM_COMMIT_LENGTH;
        uint8_t op = ops[kind - 1u];
        if (kind == 3u && (how & 0x10u) != 0u) {
            op = EPAC_COMMIT_OP_DEFAULTS;
        }
        const struct epac_can_param_commit_t m = {.op = op, .count = (uint8_t)(how & 0x1Fu)};
        (void)epac_can_param_commit_pack(f.data, &m, sizeof(f.data));
    }
    inject(&f);
}

static void param_write(uint8_t id, float value)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = EPAC_CAN_ID(NODE, EPAC_CMD_PARAM_WRITE);
    f.dlc = EPAC_CAN_PARAM_WRITE_LENGTH;
    const struct epac_can_param_write_t m = {.param_id = id, .value = value};
    (void)epac_can_param_write_pack(f.data, &m, sizeof(f.data));
    inject(&f);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fake_hal_reset();
    fake_hal.velocity_m_per_s = 0.1f;
    fake_hal.on_can_receive = on_can_receive;
    fake_hal.on_time_read = on_time_read;
    frame_pending = false;
    input_t in = {data, size};
    const uint8_t kind = take(&in);
    axis_mode = (kind & 1u) != 0u;
    force_mode = (kind & 0x10u) != 0u;
    axis_sim_init(&axis);
    start_drive();
    unsigned ticks = 0u;
    while (in.n > 0u && ticks < MAX_TICKS) {
        uint8_t op = take(&in) % 15u;
        if (axis_mode && (op >= 8u && op != 11u)) {
            op = 6u;   /* the axis mode's frames only: a tick instead */
        }
        if (op <= 5u) {
            epac_can_frame_t f = frame_from(&in);
            const uint32_t cmd = f.id & 0x1Fu;
            if (axis_mode && (cmd == EPAC_CMD_PARAM_WRITE || cmd == EPAC_CMD_PARAM_STAGE ||
                              cmd == EPAC_CMD_PARAM_COMMIT)) {
                f.id = (f.id & ~0x1Fu) | EPAC_CMD_PARAM_READ;   /* no parameter writes */
            }
            inject(&f);
        } else if (op <= 7u) {
            do_tick();
            ticks++;
        } else if (op == 8u) {
            fake_hal.clock_us += 1000u * (1u + (uint32_t)take(&in));
        } else if (op == 9u) {
            const uint8_t how = take(&in);
            const float v = take_float(&in);
            fake_hal.encoder_status = ((how & 3u) == 0u) ? EPAC_ERR_SENSOR : EPAC_OK;
            fake_hal.velocity_m_per_s = v;
        } else if (op == 10u) {
            const uint8_t how = take(&in);
            fake_hal.motor_status = ((how & 7u) == 0u) ? EPAC_ERR_ACTUATOR : EPAC_OK;
            fake_hal.can_tx_budget = ((how >> 3) & 1u) ? -1 : (int32_t)((how >> 4) & 3u);
            fake_hal.motor_enable_status = ((how & 0xC0u) == 0xC0u) ? EPAC_ERR_ACTUATOR : EPAC_OK;
        } else if (op == 13u) {
            const uint8_t how = take(&in);
            if ((how & 0x80u) != 0u) {
                start_drive();   /* a restart: the store survives it */
            } else {
                fake_hal.store_present = (how & 1u) != 0u;
                fake_hal.store_write_status = ((how & 2u) != 0u) ? EPAC_ERR_INPUT : EPAC_OK;
                const size_t at = (size_t)(how >> 2) * 3u;
                if ((how & 4u) != 0u && at < fake_hal.store_len) {
                    fake_hal.store[at] ^= (uint8_t)(1u << (how & 7u));
                }
            }
        } else if (op == 14u) {
            static const float limits[] = {INFINITY, 100.0f, 1.0e-4f, 2.0e7f, 0.0f};
            fake_hal.force_limit_n = limits[take(&in) % 5u];
        } else if (op == 11u) {
            const float vd = take_float(&in);
            if (force_mode) {
                setforce(vd, take_float(&in));
            } else {
                setvel(vd, take_float(&in));
            }
        } else {
            const uint8_t id = take(&in);
            if (id >= 128u) {
                param_set_frame(id, &in);
            } else {
                param_write(id, take_float(&in));
            }
        }
    }
    /* let everything queued drain */
    fake_hal.can_tx_budget = -1;
    for (int i = 0; i < 8; i++) {
        do_tick();
    }
    return 0;
}
