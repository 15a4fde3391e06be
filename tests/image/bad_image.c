/*
 * bad_image.c - tiny images that break one rule of tools/image-check each,
 * so tests/image/check.sh can show that every check fails when it should
 * (and passes on the GOOD variant).  Select with -DVARIANT_<name>.
 */
#include <stdint.h>
#include <stdlib.h>

int main(void);
void TIM3_IRQHandler(void);
_Noreturn void f405_fault_report(uint32_t sp, uint32_t exc_return);

volatile double sink_d;
volatile uint32_t sink_u;

#if defined(VARIANT_RAM)
uint8_t big_table[600];            /* 600 B of static RAM */
#endif

#if defined(VARIANT_HEAP)
void *_sbrk(intptr_t incr);
void *_sbrk(intptr_t incr)
{
    static uint8_t pool[64];
    (void)incr;
    return pool;
}
#endif

#if defined(VARIANT_RECURSION)
static uint32_t down(uint32_t n)
{
    return (n == 0u) ? 0u : down(n - 1u) ^ down(n / 2u);   /* two calls: no loop */
}
#endif

void TIM3_IRQHandler(void)
{
#if defined(VARIANT_DOUBLE)
    sink_d = sink_d * 1.5 + 2.0;   /* software double on an M4F */
#elif defined(VARIANT_RECURSION)
    sink_u = down(sink_u);
#elif defined(VARIANT_STACK)
    volatile uint8_t buf[600];
    buf[sink_u % 600u] = 1u;
    sink_u = buf[(sink_u + 1u) % 600u];
#elif defined(VARIANT_HEAP)
    sink_u = (uint32_t)(uintptr_t)malloc(8u);
#elif defined(VARIANT_RAM)
    sink_u = big_table[sink_u % 600u];
#else
    sink_u++;
#endif
}

_Noreturn void f405_fault_report(uint32_t sp, uint32_t exc_return)
{
    (void)sp;
    (void)exc_return;
    for (;;) {
    }
}

int main(void)
{
    for (;;) {
        __asm__ volatile("wfi");
    }
}
