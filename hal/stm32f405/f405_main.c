/*
 * f405_main.c - the board image: bring the port up, start the drive, run
 * its tick from TIM3 at the control rate; main then sleeps.
 *
 * The tick interrupt: acknowledge, read the CAN error state, run the node's
 * tick (which exchanges frames, and whose drive reads the encoder, runs the
 * compensator, writes the DAC, switches the amplifier enable as it enters
 * or leaves OperationEnabled), count an overrun when the next period already began,
 * and only then feed the IWDG: a tick that hangs or keeps overrunning
 * resets the MCU within ~20 ms.  (A ParamSave erases and programs the
 * parameter sector inside the tick, only while disabled; the flash routine
 * feeds the IWDG while it waits, and the tick counts the overruns.)
 *
 * Start-up: epac_hal_init (clock, GPIO with the enable low, DAC at the
 * zero-force code, encoder, microsecond clock, CAN), then epac_node_init
 * with the defaults, which loads the parameters stored in flash sector 3
 * over them (all or nothing), then the tick timer and the IWDG.
 */
#include <stddef.h>
#include <stdint.h>
#include "epac/epac_hal.h"
#include "epac/epac_node.h"
#include "f405_board.h"
#include "f405_port.h"

/* The instances this caller owns (outside the port's static-RAM budget,
 * see tools/image-check): the node (drive, protocol, transmit queue) and
 * the CAN receive ring. */
epac_node_t f405_node;
f405_can_ring_t f405_can_rx;

void TIM3_IRQHandler(void);
void TIM3_IRQHandler(void)
{
    const uint32_t t0 = epac_hal_time_us();
    f405_tick_ack();
    f405_can_poll();
    (void)epac_node_tick(&f405_node);   /* its drive switches the amplifier
                                           (epac_hal_motor_enable) */
    f405_tick_stats_t *ts = &f405_port.tick;
    ts->ticks++;
    if (f405_tick_overran()) {
        ts->overruns++;
    }
    ts->exec_us_last = epac_hal_time_us() - t0;
    if (ts->exec_us_last > ts->exec_us_max) {
        ts->exec_us_max = ts->exec_us_last;
    }
    f405_iwdg_refresh();
}

int main(void)
{
    if (epac_hal_init() != EPAC_OK) {
        for (;;) {                 /* safe state: amplifier off, no tick */
            f405_safe_state();
            __asm__ volatile("wfi");
        }
    }
    epac_config_f32_t cfg;
    epac_config_default_f32(&cfg);
    cfg.dt_s = 1.0f / (float)f405_port.cfg.ctrl_rate_hz;
    epac_drive_config_t dcfg;
    epac_drive_config_default(&dcfg);
    dcfg.node_id = f405_port.cfg.node_id;
    epac_param_id_t bad = EPAC_PARAM_NONE;
    if (epac_node_init(&f405_node, &cfg, &dcfg, &bad) != EPAC_OK) {
        f405_port.init_error = F405_INIT_DRIVE;
        for (;;) {
            f405_safe_state();
            __asm__ volatile("wfi");
        }
    }
    if (f405_tick_timer_start(f405_port.clock.tim_apb1_hz, f405_port.cfg.ctrl_rate_hz) != EPAC_OK) {
        f405_port.init_error = F405_INIT_TICK;
        for (;;) {
            f405_safe_state();
            __asm__ volatile("wfi");
        }
    }
    f405_iwdg_start();
    for (;;) {
        __asm__ volatile("wfi");
    }
}

_Noreturn void f405_fault_report(uint32_t sp, uint32_t exc_return)
{
    f405_fault_record_t *r = &f405_fault_record;
    uint32_t ipsr;
    __asm__ volatile("mrs %0, ipsr" : "=r"(ipsr));
    const uint32_t count = (r->magic == F405_FAULT_MAGIC) ? r->count + 1u : 1u;
    r->ipsr = ipsr & 0x1FFu;
    r->cfsr = F405_SCB->CFSR;
    r->hfsr = F405_SCB->HFSR;
    r->bfar = F405_SCB->BFAR;
    r->sp = sp;
    r->lr = exc_return;
    /* the stacked PC is at sp + 24 if the frame lies inside the stack */
    const uint32_t lo = (uint32_t)(uintptr_t)&_sstack;
    const uint32_t hi = (uint32_t)(uintptr_t)&_estack;
    r->pc = (sp >= lo && sp + 32u <= hi) ? *(const uint32_t *)(uintptr_t)(sp + 24u) : 0u;
    r->file = NULL;
    r->line = 0;
    r->count = count;
    r->magic = F405_FAULT_MAGIC;
    for (;;) {                     /* the IWDG, if started, resets the MCU */
        f405_safe_state();
    }
}

_Noreturn void f405_assert_stop(const char *file, int line)
{
    f405_safe_state();
    __asm__ volatile("cpsid i" ::: "memory");
    f405_fault_record_t *r = &f405_fault_record;
    const uint32_t count = (r->magic == F405_FAULT_MAGIC) ? r->count + 1u : 1u;
    r->ipsr = 0u;
    r->cfsr = 0u;
    r->hfsr = 0u;
    r->bfar = 0u;
    r->sp = 0u;
    r->pc = 0u;
    r->lr = 0u;
    r->file = file;
    r->line = line;
    r->count = count;
    r->magic = F405_FAULT_MAGIC;
    for (;;) {
        f405_safe_state();
    }
}
