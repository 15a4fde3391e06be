/*
 * f405_semihost.c - semihosting calls (ARM semihosting v2: the operation in
 * r0, its argument block in r1, BKPT 0xAB).
 */
#include <stdint.h>
#include "f405_semihost.h"

#define SYS_WRITE0 0x04u
#define SYS_EXIT_EXTENDED 0x20u
#define ADP_STOPPED_APPLICATION_EXIT 0x20026u

static uint32_t semihost(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void f405_sh_puts(const char *s)
{
    (void)semihost(SYS_WRITE0, s);
}

void f405_sh_putu(uint32_t v)
{
    char buf[11];
    int i = 10;
    buf[i] = '\0';
    do {
        buf[--i] = (char)('0' + (v % 10u));
        v /= 10u;
    } while (v != 0u && i > 0);
    f405_sh_puts(&buf[i]);
}

_Noreturn void f405_sh_exit(uint32_t status)
{
    const uint32_t block[2] = { ADP_STOPPED_APPLICATION_EXIT, status };
    for (;;) {
        (void)semihost(SYS_EXIT_EXTENDED, block);
    }
}
