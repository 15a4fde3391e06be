/*
 * f405_semihost.h - ARM semihosting (a debugger or QEMU with -semihosting)
 * for the QEMU-only images (bench, PIL): text out and exit.  Never linked
 * into the board image: on a board without a debugger the BKPT would fault.
 */
#ifndef F405_SEMIHOST_H
#define F405_SEMIHOST_H

#include <stdint.h>

/** Write a NUL-terminated string to the host console (SYS_WRITE0). */
void f405_sh_puts(const char *s);
/** Write an unsigned decimal number. */
void f405_sh_putu(uint32_t v);
/** End the emulation with an exit status (SYS_EXIT_EXTENDED). */
_Noreturn void f405_sh_exit(uint32_t status);

#endif /* F405_SEMIHOST_H */
