/*
 * f405.ld - memory layout of the epac image on the STM32F405RG.
 *
 * Flash (1 MiB at 0x0800 0000, sectors 0-3 of 16 KiB, 4 of 64 KiB, 5-11 of
 * 128 KiB): the image lives in sectors 0-2 (48 KiB, it needs < 32 KiB);
 * sector 3 (16 KiB) holds the parameter records (f405_flash.c): a small
 * sector erases fast, and nothing of the image shares it.  Sectors 4-11 are
 * left free.
 *
 * RAM: the stack is the bottom 8 KiB of SRAM1 (0x2000 0000 - 0x2000 1FFF):
 * the initial SP is the top of that region, 0x2000 2000, and the stack
 * grows down towards 0x2000 0000.  Directly below SRAM the address space is
 * reserved (0x1FFF C010 - 0x1FFF FFFF, above the option bytes), so an
 * overflow faults on its first push (a precise BusFault) instead of silently
 * overwriting .data/.bss: the guard costs no RAM and no MPU region.  The
 * fault entry resets the SP to the top before it runs any C, so it works on
 * an overflowed stack.  8 KiB is far above the worst case that
 * tools/image-check computes (every interrupt nested on main).  .data, .bss
 * and .noinit follow in the remaining 120 KiB of SRAM1+SRAM2.
 *
 * Why not the bottom of the 64 KiB CCM, the other reserved-hole guard:
 * QEMU's netduinoplus2 (the F405 model the PIL and the boot test run on)
 * does not map CCM in QEMU 7.2, and the image must boot there unchanged.
 * CCM stays free.
 */
ENTRY(Reset_Handler)

MEMORY
{
    FLASH  (rx)  : ORIGIN = 0x08000000, LENGTH = 48K
    PARAMS (r)   : ORIGIN = 0x0800C000, LENGTH = 16K
    STACK  (rw)  : ORIGIN = 0x20000000, LENGTH = 8K
    SRAM   (rwx) : ORIGIN = 0x20002000, LENGTH = 120K
    CCM    (rw)  : ORIGIN = 0x10000000, LENGTH = 64K
}

_sstack = ORIGIN(STACK);
_estack = ORIGIN(STACK) + LENGTH(STACK);
_param_start = ORIGIN(PARAMS);
_param_end = ORIGIN(PARAMS) + LENGTH(PARAMS);

SECTIONS
{
    .isr_vector ORIGIN(FLASH) :
    {
        KEEP(*(.isr_vector))
    } > FLASH

    .text :
    {
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > FLASH

    .ARM.exidx :
    {
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    } > FLASH

    /* initialised data and the RAM-resident flash routines, copied at reset */
    .data : ALIGN(4)
    {
        _sdata = .;
        *(.data .data.*)
        *(.ramfunc .ramfunc.*)
        . = ALIGN(4);
        _edata = .;
    } > SRAM AT > FLASH
    _sidata = LOADADDR(.data);

    .bss (NOLOAD) : ALIGN(4)
    {
        _sbss = .;
        *(.bss .bss.*)
        *(COMMON)
        . = ALIGN(4);
        _ebss = .;
    } > SRAM

    /* kept across a watchdog reset: the fault record */
    .noinit (NOLOAD) : ALIGN(4)
    {
        *(.noinit .noinit.*)
        . = ALIGN(4);
    } > SRAM

    .stack (NOLOAD) :
    {
        . = . + LENGTH(STACK);
    } > STACK

    /DISCARD/ :
    {
        *(.init) *(.fini) *(.init_array*) *(.fini_array*) *(.preinit_array*)
    }
}
