/*
 * f405_bench_main.c - make bench-mcu: instructions per compensator step and
 * per drive tick on the Cortex-M4F, counted by QEMU.
 *
 * Counter: QEMU 7.2 runs its STM32 timers from the virtual clock at 1 GHz;
 * with -icount shift=0 every instruction advances that clock by exactly
 * 1 ns, so TIM2 with prescaler 0 counts executed instructions.  The image
 * checks this itself first: a loop of 2 x 1000 instructions must count
 * 2000 more than an empty region (else it says so and exits 2).  Every
 * figure is the counter difference around one call minus the empty-region
 * overhead.
 *
 * Workload: the paper's sine v_d = 10 sin(10 t) m/s, 1 kHz, 2000 periods,
 * with this image's own HAL (no peripherals): the encoder returns v, the
 * force is recorded, the clock advances 1000 us per tick, every CAN frame
 * is accepted.
 *   compensator step   epac_compensator_step_f32 alone (steps 2..2000), in
 *                      the paper's adaptive mode and in the robust mode
 *                      (epac_robust.h):
 *                      - closed loop: v is the SIL's plant (sil/sil_world.h,
 *                        paper Table 1, ideal sensor and actuator) driven by
 *                        the step's own force, as on an axis;
 *                      - open loop: v measured 1 % short of v_d whatever
 *                        the force, a model error that never goes away (the
 *                        robust mode's estimates sit at their bounds, its
 *                        monitor flags the model and the integral runs: its
 *                        costliest path), on the sine and at low speed
 *                        (0.1 sin(t) m/s, where the Stribeck exponential is
 *                        never skipped and pre-sliding alternates with
 *                        sliding)
 *   drive tick         the port's whole tick, epac_node_tick (frames in, the
 *                      drive's tick, frames out); plain: enabled, no frame
 *                      in, telemetry off, no heartbeat due
 *   + SetVelocity      the same with one SetVelocity frame received per tick
 *   + telemetry        telemetry at the control rate (3 frames per tick)
 *   + heartbeat        the ticks on which a heartbeat is due (every 10 ms)
 * Each line: mean, min, max over the measured calls.  Semihosting prints
 * them; QEMU exits with the image's status.
 */
#include <math.h>
#include <stdint.h>
#include <string.h>
#include "epac/epac_compensator.h"
#include "epac/epac_node.h"
#include "epac_can.h"
#include "epac/epac_hal.h"
#include "null/epac_port_null.h"
#include "f405_regs.h"
#include "f405_semihost.h"
#include "sil_world.h"

#define N_TICKS 2000u
#define DT_S 1e-3f

int main(void);
_Noreturn void f405_fault_report(uint32_t sp, uint32_t exc_return);

/* ---- the bench's HAL: the null port (hal/null/epac_port_null.h) ------------------ */
static epac_can_frame_t bench_rx;     /* the frame for the next tick, if any */

_Noreturn void epac_hal_assert_failed(const char *file, int line)
{
    (void)line;
    f405_sh_puts("assert failed: ");
    f405_sh_puts(file);
    f405_sh_puts("\n");
    f405_sh_exit(3u);
}
_Noreturn void f405_fault_report(uint32_t sp, uint32_t exc_return)
{
    (void)sp;
    (void)exc_return;
    f405_sh_puts("fault\n");
    f405_sh_exit(3u);
}

/* ---- counting ------------------------------------------------------------------------ */
static inline uint32_t count_now(void)
{
    return F405_TIM2->CNT;
}

typedef struct {
    uint64_t sum;
    uint32_t n;
    uint32_t min;
    uint32_t max;
} stats_t;

static uint32_t overhead;

static void stats_add(stats_t *s, uint32_t raw)
{
    const uint32_t v = raw - overhead;
    s->sum += v;
    s->n++;
    s->min = (s->n == 1u || v < s->min) ? v : s->min;
    s->max = (v > s->max) ? v : s->max;
}

static void stats_print(const char *label, const stats_t *s)
{
    f405_sh_puts(label);
    f405_sh_putu((uint32_t)((s->sum + s->n / 2u) / s->n));
    f405_sh_puts(" instructions (mean of ");
    f405_sh_putu(s->n);
    f405_sh_puts("; min ");
    f405_sh_putu(s->min);
    f405_sh_puts(", max ");
    f405_sh_putu(s->max);
    f405_sh_puts(")\n");
}

static void calibrate(void)
{
    F405_TIM2->PSC = 0u;
    F405_TIM2->ARR = 0xFFFFFFFFu;
    F405_TIM2->EGR = TIM_EGR_UG;
    F405_TIM2->CR1 = TIM_CR1_CEN;
    uint32_t a = count_now();
    uint32_t b = count_now();
    overhead = b - a;
    uint32_t k = 1000u;
    a = count_now();
    __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(k) :: "cc");
    b = count_now();
    /* the loop adds its 2000 instructions and the two that set k up */
    const uint32_t loop = b - a - overhead;
    if (loop < 2000u || loop > 2003u) {
        f405_sh_puts("bench-mcu: the counter does not count instructions (run under -icount shift=0): 2000-instruction loop counted ");
        f405_sh_putu(loop);
        f405_sh_puts("\n");
        f405_sh_exit(2u);
    }
}

/* v_d = a sin(w t), v 1 % short of it */
static void wave_at(uint32_t i, float a_m_per_s, float w_rad_per_s, float *v, float *vd,
                    float *vd_dot)
{
    const float t = (float)i * DT_S;
    *vd = a_m_per_s * sinf(w_rad_per_s * t);
    *vd_dot = a_m_per_s * w_rad_per_s * cosf(w_rad_per_s * t);
    *v = 0.99f * *vd;
}

static void sine_at(uint32_t i, float *v, float *vd, float *vd_dot)
{
    wave_at(i, 10.0f, 10.0f, v, vd, vd_dot);
}

/* The paper's idealised drive (no force or velocity limit): the workload's
 * 10 m/s sine is beyond a flashed drive's default limits (500 N, 2 m/s). */
static void paper_config(epac_config_f32_t *cfg)
{
    epac_config_default_f32(cfg);
    cfg->force_max_n = 0.0f;
    cfg->v_max_m_per_s = 0.0f;
}

#ifdef BENCH_PARTS
static void bench_parts(const epac_compensator_f32_t *c);
#endif

/* The plant of a closed-loop run: the model's (paper Table 1), or one with
 * the mass and the five friction levels times `scale` (make compare's
 * "heavy" row: 3), which the model does not know of. */
typedef enum { LOOP_OPEN, LOOP_CLOSED } loop_t;

/* One compensator run: mode, the wave v_d = a sin(w t); closed: v from the
 * SIL's plant (scaled by plant_scale) under the step's force, else v 1 %
 * short of v_d. */
static void bench_compensator(const char *label, epac_mode_t mode, float a_m_per_s,
                              float w_rad_per_s, loop_t loop, double plant_scale)
{
    static sil_world_t world;
    const bool closed = (loop == LOOP_CLOSED);
    if (closed) {
        sil_world_config_t wcfg;
        sil_world_config_default(&wcfg);
        sil_plant_params_t *p = &wcfg.plant;
        p->mass_kg *= plant_scale;
        p->sigma0_n_per_m *= plant_scale;
        p->sigma1_ns_per_m *= plant_scale;
        p->sigma2_ns_per_m *= plant_scale;
        p->fc_n *= plant_scale;
        p->fs_n *= plant_scale;
        if (sil_world_init(&world, &wcfg, NULL) != 0) {
            f405_sh_puts("bench-mcu: plant init failed\n");
            f405_sh_exit(3u);
        }
    }
    epac_config_f32_t cfg;
    paper_config(&cfg);
    cfg.mode = mode;
    static epac_compensator_f32_t comp;
    epac_param_id_t bad = EPAC_PARAM_NONE;
    if (epac_compensator_init_f32(&comp, &cfg, &bad) != EPAC_OK) {
        f405_sh_puts("bench-mcu: compensator init failed\n");
        f405_sh_exit(3u);
    }
    stats_t s = {0};
    for (uint32_t i = 0u; i < N_TICKS; i++) {
        epac_comp_in_f32_t in = { .dt_s = DT_S };
        wave_at(i, a_m_per_s, w_rad_per_s, &in.v_m_per_s, &in.vd_m_per_s, &in.vd_dot_m_per_s2);
        if (closed) {
            in.v_m_per_s = (float)sil_world_measure(&world);
        }
        const uint32_t a = count_now();
        /* as the application calls it: the output read in comp.out */
        const epac_status_t st = epac_compensator_step_f32(&comp, &in, NULL);
        const uint32_t b = count_now();
        if (st != EPAC_OK) {
            f405_sh_puts("bench-mcu: compensator step failed\n");
            f405_sh_exit(3u);
        }
        if (i > 0u) {                 /* the first step only primes the observer */
            stats_add(&s, b - a);
        }
        epac_port_null.force_n = comp.out.u_n;
        if (closed && sil_world_advance(&world, (double)comp.out.u_n, (double)DT_S) != 0) {
            f405_sh_puts("bench-mcu: plant step failed\n");
            f405_sh_exit(3u);
        }
    }
#ifdef BENCH_PARTS
    (void)label;
    bench_parts(&comp);
#else
    stats_print(label, &s);
#endif
}

#ifdef BENCH_PARTS
/* Where a step's instructions go: its parts, called alone on the state of
 * comp and the same inputs (each includes its own call and return).  In an
 * image of its own (epac-bench-parts.elf): called from here the parts are
 * no longer inlined into the step, which would change what the first
 * image measures. */
static void bench_parts(const epac_compensator_f32_t *c)
{
    epac_compensator_f32_t comp = *c;
    /* where a step's instructions go: its parts, called alone on the same
     * state and inputs (each includes its own call and return) */
    stats_t rho = {0};
    stats_t obs = {0};
    stats_t ada = {0};
    stats_t ctl = {0};
    epac_adapt_f32_t adapt = comp.adapt;
    epac_observer_f32_t observer = comp.observer;
    for (uint32_t i = 1u; i < 200u; i++) {
        float v = 0.0f;
        float vd = 0.0f;
        float vd_dot = 0.0f;
        sine_at(i, &v, &vd, &vd_dot);
        uint32_t a = count_now();
        const float r = epac_rho_f32(&comp.friction, v);
        uint32_t b = count_now();
        stats_add(&rho, b - a);
        a = count_now();
        (void)epac_observer_step_f32(&observer, v, adapt.alpha_hat * r, epac_port_null.force_n,
                                      DT_S);
        b = count_now();
        stats_add(&obs, b - a);
        const epac_adapt_in_f32_t ain = { .e_o_m_per_s = v - observer.vhat_m_per_s,
                                          .vtilde_m_per_s = v - vd, .zhat_m = observer.zhat_m,
                                          .rho_per_s = r, .sat_dir = 0 };
        a = count_now();
        epac_adapt_step_f32(&adapt, &ain, DT_S);
        b = count_now();
        stats_add(&ada, b - a);
        a = count_now();
        epac_port_null.force_n = epac_controller_step_f32(&comp.controller, v, vd, vd_dot, observer.zhat_m,
                                               adapt.alpha_hat, r);
        b = count_now();
        stats_add(&ctl, b - a);
    }
    stats_print("  of which rho (eq. 23 via epac_expf): ", &rho);
    stats_print("  of which observer step (eq. 14): ", &obs);
    stats_print("  of which adaptation step (eq. 17): ", &ada);
    stats_print("  of which controller step (eq. 16): ", &ctl);
}
#endif

static epac_can_frame_t command_frame(uint8_t command)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = EPAC_CAN_ID(1u, EPAC_CMD_COMMAND);
    f.dlc = 1u;
    f.data[0] = command;
    return f;
}

static epac_can_frame_t setvel_frame(float vd, float vd_dot)
{
    struct epac_can_set_velocity_t m;
    (void)epac_can_set_velocity_init(&m);
    m.vd = vd;
    m.vd_dot = vd_dot;
    epac_can_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = EPAC_CAN_ID(1u, EPAC_CMD_SET_VELOCITY);
    f.dlc = 8u;
    (void)epac_can_set_velocity_pack(f.data, &m, sizeof(f.data));
    return f;
}

/* A drive run: mode, telemetry rate, heartbeat period, SetVelocity each
 * tick; only_heartbeat_ticks measures just the ticks on which one is due. */
static void bench_drive(const char *label, epac_mode_t mode, float telemetry_hz,
                        uint32_t heartbeat_ms, bool setvel, bool only_heartbeat_ticks)
{
    static epac_node_t n;
    epac_config_f32_t cfg;
    paper_config(&cfg);
    cfg.mode = mode;
    epac_drive_config_t dcfg;
    epac_drive_config_default(&dcfg);
    dcfg.watchdog_ms = 0u;
    dcfg.telemetry_hz = telemetry_hz;
    dcfg.heartbeat_ms = heartbeat_ms;
    epac_param_id_t bad = EPAC_PARAM_NONE;
    epac_port_null.time_us = 0u;
    if (epac_node_init(&n, &cfg, &dcfg, &bad) != EPAC_OK) {
        f405_sh_puts("bench-mcu: drive init failed\n");
        f405_sh_exit(3u);
    }
    bench_rx = command_frame(1u);          /* Enable */
    epac_port_null_frames(&bench_rx, 1u);
    float v = 0.0f;
    float vd = 0.0f;
    float vd_dot = 0.0f;
    (void)epac_node_tick(&n);              /* tick 0: enable, first heartbeat */
    stats_t s = {0};
    for (uint32_t i = 1u; i < N_TICKS; i++) {
        epac_port_null.time_us += 1000u;
        sine_at(i, &v, &vd, &vd_dot);
        epac_port_null.v_m_per_s = v;
        if (setvel) {
            bench_rx = setvel_frame(vd, vd_dot);
            epac_port_null_frames(&bench_rx, 1u);
        } else if (i == 1u) {
            (void)epac_drive_set_velocity(&n.drive, vd, vd_dot);
        }
        epac_drive_status_t ds;
        epac_node_status(&n, &ds);
        const uint32_t hb_before = ds.drive.heartbeats;
        const uint32_t a = count_now();
        (void)epac_node_tick(&n);
        const uint32_t b = count_now();
        epac_node_status(&n, &ds);
        const bool hb_due = ds.drive.heartbeats != hb_before;   /* one went out in this tick */
        if (ds.state != EPAC_STATE_OPERATION_ENABLED) {
            f405_sh_puts("bench-mcu: the drive left OperationEnabled\n");
            f405_sh_exit(3u);
        }
        if (!only_heartbeat_ticks || hb_due) {
            if (i > 1u) {                  /* tick 1 primes the observer */
                stats_add(&s, b - a);
            }
        }
    }
    stats_print(label, &s);
}

#ifdef BENCH_PARTS
/* Where a telemetry tick's instructions go: the protocol's telemetry packing
 * and the queue's flush to the HAL, called alone on an enabled drive (in
 * the parts image, where they are functions of their own). */
static void bench_telemetry_parts(void)
{
    static epac_node_t n;
    epac_drive_t *d = &n.drive;
    epac_config_f32_t cfg;
    paper_config(&cfg);
    epac_drive_config_t dcfg;
    epac_drive_config_default(&dcfg);
    dcfg.watchdog_ms = 0u;
    dcfg.telemetry_hz = 0.0f;
    epac_param_id_t bad = EPAC_PARAM_NONE;
    epac_port_null.time_us = 0u;
    if (epac_node_init(&n, &cfg, &dcfg, &bad) != EPAC_OK ||
        epac_drive_command(d, EPAC_DRIVE_CMD_ENABLE) != EPAC_OK) {
        f405_sh_puts("bench-mcu: drive init failed\n");
        f405_sh_exit(3u);
    }
    stats_t pack = {0};
    stats_t flush = {0};
    stats_t hb = {0};
    for (uint32_t i = 1u; i < 200u; i++) {
        epac_port_null.time_us += 1000u;
        float v = 0.0f;
        float vd = 0.0f;
        float vd_dot = 0.0f;
        sine_at(i, &v, &vd, &vd_dot);
        epac_port_null.v_m_per_s = v;
        (void)epac_drive_set_velocity(d, vd, vd_dot);
        (void)epac_node_tick(&n);
        uint32_t a = count_now();
        epac_protocol_queue_telemetry(&n.proto, &n.txq, d);
        uint32_t b = count_now();
        stats_add(&pack, b - a);
        a = count_now();
        (void)epac_txq_flush(&n.txq);
        b = count_now();
        stats_add(&flush, b - a);
        a = count_now();
        epac_protocol_queue_heartbeat(&n.proto, &n.txq, d);
        b = count_now();
        stats_add(&hb, b - a);
        (void)epac_txq_flush(&n.txq);
    }
    stats_print("  of which telemetry packed and queued (3 frames): ", &pack);
    stats_print("  of which queue to the HAL (3 frames): ", &flush);
    stats_print("  a heartbeat packed and queued: ", &hb);
}
#endif

int main(void)
{
    calibrate();
    bench_compensator("compensator step: ", EPAC_MODE_ADAPTIVE, 10.0f, 10.0f, LOOP_OPEN, 1.0);
#ifdef BENCH_PARTS
    bench_telemetry_parts();
    f405_sh_exit(0u);
#endif
    bench_compensator("compensator step (robust mode): ", EPAC_MODE_ROBUST, 10.0f, 10.0f,
                      LOOP_OPEN, 1.0);
    bench_compensator("compensator step, low speed 0.1 sin(t): ", EPAC_MODE_ADAPTIVE, 0.1f, 1.0f,
                      LOOP_OPEN, 1.0);
    bench_compensator("compensator step, low speed 0.1 sin(t) (robust mode): ", EPAC_MODE_ROBUST,
                      0.1f, 1.0f, LOOP_OPEN, 1.0);
    bench_compensator("compensator step, closed loop on the plant: ", EPAC_MODE_ADAPTIVE, 10.0f,
                      10.0f, LOOP_CLOSED, 1.0);
    bench_compensator("compensator step, closed loop on the plant (robust mode): ",
                      EPAC_MODE_ROBUST, 10.0f, 10.0f, LOOP_CLOSED, 1.0);
    bench_compensator("compensator step, closed loop, plant 3x the model, sin(5 t): ",
                      EPAC_MODE_ADAPTIVE, 1.0f, 5.0f, LOOP_CLOSED, 3.0);
    bench_compensator("compensator step, closed loop, plant 3x the model, sin(5 t) (robust mode): ",
                      EPAC_MODE_ROBUST, 1.0f, 5.0f, LOOP_CLOSED, 3.0);
    bench_drive("drive tick (plain): ", EPAC_MODE_ADAPTIVE, 0.0f, 10000u, false, false);
    bench_drive("drive tick (plain, robust mode): ", EPAC_MODE_ROBUST, 0.0f, 10000u, false, false);
    bench_drive("drive tick (SetVelocity received): ", EPAC_MODE_ADAPTIVE, 0.0f, 10000u, true,
                false);
    bench_drive("drive tick (telemetry every tick): ", EPAC_MODE_ADAPTIVE, 1000.0f, 10000u, false,
                false);
    bench_drive("drive tick (heartbeat due): ", EPAC_MODE_ADAPTIVE, 0.0f, 10u, false, true);
    f405_sh_puts("counted by QEMU netduinoplus2 -icount shift=0 (TIM2 = instructions), -Os, measurement overhead ");
    f405_sh_putu(overhead);
    f405_sh_puts(" subtracted\n");
    f405_sh_exit(0u);
}
