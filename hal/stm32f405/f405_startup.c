/*
 * f405_startup.c - reset and exception entry of the STM32F405 images: the
 * vector table at 0x0800 0000, the reset handler (FPU on before any float
 * code, .data copied, .bss cleared, then main), and one fault entry behind
 * every fault and default vector that first drops the force.
 *
 * The images (board, PIL, bench) provide main, the interrupt handlers they
 * use (TIM3_IRQHandler, CAN1_RX0_IRQHandler, USART1_IRQHandler) and
 * f405_fault_report; everything else lands in the fault entry.
 */
#include <stddef.h>
#include <stdint.h>
#include "f405_board.h"
#include "f405_regs.h"

/* Linker script symbols (f405.ld). */
extern uint32_t _sidata;
extern uint32_t _sdata;
extern uint32_t _edata;
extern uint32_t _sbss;
extern uint32_t _ebss;

int main(void);
void Reset_Handler(void);
void f405_fault_entry(void);
void TIM3_IRQHandler(void) __attribute__((weak, alias("f405_fault_entry")));
void CAN1_RX0_IRQHandler(void) __attribute__((weak, alias("f405_fault_entry")));
void USART1_IRQHandler(void) __attribute__((weak, alias("f405_fault_entry")));

/* Mid-scale until epac_hal_init computes it from the board config. */
volatile uint32_t f405_dac_zero_code = 2048u;
/* The enable's words, active high until the board's settings say otherwise
 * (a fault before the startup code copied .data finds RAM's content: a
 * BSRR word of 0 changes no pin, and the pin then is still the reset
 * state's floating input, held off by the board's pull resistor). */
volatile uint32_t f405_amp_off_bsrr = F405_AMP_EN_BSRR_OFF;
volatile uint32_t f405_amp_on_bsrr = F405_AMP_EN_BSRR_ON;
f405_fault_record_t f405_fault_record __attribute__((section(".noinit")));

typedef void (*f405_vector_t)(void);

/* 16 system entries, then the 82 interrupts.  Entry 0 is the initial MSP. */
__attribute__((section(".isr_vector"), used))
const f405_vector_t f405_vectors[16u + F405_IRQ_COUNT] = {
    (f405_vector_t)(uintptr_t)&_estack,
    Reset_Handler,
    f405_fault_entry,                  /* NMI */
    f405_fault_entry,                  /* HardFault */
    f405_fault_entry,                  /* MemManage */
    f405_fault_entry,                  /* BusFault */
    f405_fault_entry,                  /* UsageFault */
    NULL, NULL, NULL, NULL,            /* reserved */
    f405_fault_entry,                  /* SVCall */
    f405_fault_entry,                  /* DebugMonitor */
    NULL,                              /* reserved */
    f405_fault_entry,                  /* PendSV */
    f405_fault_entry,                  /* SysTick */
    /* IRQ 0..81 */
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    CAN1_RX0_IRQHandler,   /* IRQ 20 */
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    TIM3_IRQHandler,   /* IRQ 29 */
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    USART1_IRQHandler,   /* IRQ 37 */
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
    f405_fault_entry,
};

/* The reset handler uses no floating point itself: the FPU is off until its
 * first statement.  It runs on the stack the core loaded from entry 0. */
__attribute__((noreturn, used))
void Reset_Handler(void)
{
    F405_SCB->CPACR |= SCB_CPACR_CP10_CP11_FULL;
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    /* lazy FP stacking: an interrupt saves S0-S15 only if it uses the FPU */
    F405_FPCCR |= FPCCR_ASPEN | FPCCR_LSPEN;

    const uint32_t *src = &_sidata;
    for (uint32_t *dst = &_sdata; dst < &_edata;) {
        *dst++ = *src++;
    }
    for (uint32_t *dst = &_sbss; dst < &_ebss;) {
        *dst++ = 0u;
    }
    F405_SCB->VTOR = F405_FLASH_BASE;
    /* configurable faults get their own exceptions (all reach the fault
     * entry); integer division by zero traps instead of returning 0 */
    F405_SCB->SHCSR |= SCB_SHCSR_MEMFAULTENA | SCB_SHCSR_BUSFAULTENA | SCB_SHCSR_USGFAULTENA;
    F405_SCB->CCR |= SCB_CCR_DIV_0_TRP;
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    (void)main();
    f405_fault_entry();   /* main never returns; if it does, stop safely */
    for (;;) {
    }
}

/*
 * Every fault and every unexpected interrupt.  Naked, in assembly, so that
 * its first instructions need neither a stack nor the FPU:
 *   1. amplifier enable off (one load of the board polarity's word, one
 *      store to GPIOB_BSRR),
 *   2. DAC to the zero-force code (one load, one store),
 *   3. note MSP and EXC_RETURN, reset MSP to the top of the stack (the
 *      fault may be a stack overflow), and only then branch to C.
 */
__attribute__((naked))
void f405_fault_entry(void)
{
    __asm__ volatile(
        "cpsid i\n\t"
        "ldr r0, =%c[bsrr]\n\t"
        "ldr r1, =f405_amp_off_bsrr\n\t"
        "ldr r1, [r1]\n\t"
        "str r1, [r0]\n\t"
        "ldr r0, =%c[dhr]\n\t"
        "ldr r1, =f405_dac_zero_code\n\t"
        "ldr r1, [r1]\n\t"
        "str r1, [r0]\n\t"
        "mrs r0, msp\n\t"
        "mov r1, lr\n\t"
        "ldr r2, =_estack\n\t"
        "msr msp, r2\n\t"
        "b f405_fault_report\n\t"
        ".ltorg\n\t"
        :
        : [bsrr] "i" (0x40020418u), [dhr] "i" (0x40007408u));
}

/* The register addresses in the assembly above, checked against the
 * definitions (GPIOB_BSRR, DAC_DHR12R1). */
_Static_assert(0x40020400u + 0x18u == 0x40020418u, "GPIOB BSRR address");
_Static_assert(0x40007400u + 0x08u == 0x40007408u, "DAC DHR12R1 address");
